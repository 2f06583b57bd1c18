/* Shared helpers of the `ema` subcommands: messages, exit codes, outputs removed on interruption. */
#ifndef EMA_CLI_H
#define EMA_CLI_H

#include <stdio.h>
#include "ema.h"

enum { EXIT_RUNTIME = 1, EXIT_USAGE = 2 };

/* Subcommand entry points: argv[0] is the subcommand name. */
int cmd_frf(int argc, char **argv);
int cmd_modes(int argc, char **argv);
int cmd_synth(int argc, char **argv);
int cmd_mac(int argc, char **argv);
int cmd_tire(int argc, char **argv);
int cmd_tire_fit(int argc, char **argv); /* `ema tire fit`, called by cmd_tire */
int cmd_simulate(int argc, char **argv);
int cmd_diagnose(int argc, char **argv);
int cmd_report(int argc, char **argv);

/* Print "ema <cmd>: <msg>\n" to stderr. */
void cli_error(const char *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Print "ema <cmd>: <detail of err>" (or the status text if the detail is empty); returns 1. */
int cli_fail(const char *cmd, const ema_error *err);

/* Put "file: " in front of the detail of err (its status text when the detail is empty). */
void cli_prefix_error(ema_error *err, const char *file);

/* ema_uff_read_frf_set, then "ema <cmd>: <path>: warning: ..." on stderr when the reader
 * tolerated something in the file (set->warning). Returns its status. */
ema_status cli_read_frf_set(const char *cmd, const char *path, ema_frf_set **set, ema_error *err);

/* Usage error: "ema <cmd>: <msg>" and "Try 'ema <cmd> --help'."; returns EXIT_USAGE. */
int cli_usage(const char *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Register an output path so that SIGINT/SIGTERM removes its temporary file before exiting
 * (installs the handlers on first use). Up to 64 outputs. */
void cli_register_output(const char *path);

/* After a runtime error: remove the temporary files and every output of this run already in
 * place, so that a failed run leaves no partial set of outputs (called by the dispatcher). */
void cli_discard_outputs(void);

/* Also remove, on SIGINT/SIGTERM/SIGHUP or cli_discard_outputs, every "<name>.tmp.<pid>" of this
 * run in folder dir (outputs whose names only the library knows, such as the report's plots).
 * One folder per run; dir must exist. */
void cli_register_temp_dir(const char *dir);

/* True when progress lines should be printed (stderr is a terminal and not quiet). */
int cli_progress_enabled(int quiet);

/* Print "\r<cmd>: <msg>" on stderr (no newline); cli_progress_done ends the line. */
void cli_progress(const char *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
void cli_progress_done(void);

/* Parse the whole of s as a finite double into out; returns 0 on success, -1 (out untouched)
 * otherwise. */
int cli_parse_double(const char *s, double *out);

/* Parse "LO:HI" into two doubles; returns 0 on success. */
int cli_parse_range(const char *s, double *lo, double *hi);

/* Parse a comma-separated list of doubles into out (at most cap); returns the count or -1. */
int cli_parse_list(const char *s, double *out, int cap);

/* Open an input for reading ("-" is stdin); prints the error and returns NULL on failure. */
FILE *cli_open_input(const char *cmd, const char *path);

#endif
