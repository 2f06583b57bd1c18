/* Shared helpers of the `ema` subcommands. */
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli.h"

void cli_error(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "ema %s: ", cmd);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

int cli_fail(const char *cmd, const ema_error *err)
{
    const char *d = ema_error_detail(err);
    cli_error(cmd, "%s", d[0] ? d : ema_strerror(err ? err->status : EMA_EINTERNAL));
    return EXIT_RUNTIME;
}

int cli_usage(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "ema %s: ", cmd);
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "\nTry 'ema %s --help'.\n", cmd);
    va_end(ap);
    return EXIT_USAGE;
}

#define MAX_OUTPUTS 64
static char tmp_names[MAX_OUTPUTS][4300];
static char out_names[MAX_OUTPUTS][4096];
static struct stat out_before[MAX_OUTPUTS]; /* the final path when registered */
static int out_existed[MAX_OUTPUTS];
static volatile sig_atomic_t n_tmp_names;

/* Remove the temporary files, and the outputs this run already put in place: a regular file at a
 * registered path that was not there, or was another file, when the path was registered. Only
 * async-signal-safe calls (stat, unlink). */
static void remove_outputs(void)
{
    for (int i = 0; i < n_tmp_names; i++) {
        unlink(tmp_names[i]);
        struct stat now;
        if (stat(out_names[i], &now) == 0 && S_ISREG(now.st_mode) &&
            (!out_existed[i] || now.st_ino != out_before[i].st_ino ||
             now.st_dev != out_before[i].st_dev))
            unlink(out_names[i]);
    }
}

static void on_signal(int sig)
{
    remove_outputs();
    signal(sig, SIG_DFL);
    raise(sig);
}

void cli_discard_outputs(void)
{
    remove_outputs();
    n_tmp_names = 0;
}

void cli_register_output(const char *path)
{
    if (!path || strcmp(path, "-") == 0 || n_tmp_names >= MAX_OUTPUTS)
        return;
    if (n_tmp_names == 0) {
        struct sigaction sa;
        memset(&sa, 0, sizeof sa);
        sa.sa_handler = on_signal;
        sigemptyset(&sa.sa_mask);
        sigaction(SIGINT, &sa, NULL);
        sigaction(SIGTERM, &sa, NULL);
        sigaction(SIGHUP, &sa, NULL);
    }
    int i = n_tmp_names;
    ema_outfile_tmp_name(tmp_names[i], sizeof tmp_names[0], path, (long)getpid());
    snprintf(out_names[i], sizeof out_names[0], "%s", path);
    out_existed[i] = stat(path, &out_before[i]) == 0;
    n_tmp_names = i + 1;
}

int cli_progress_enabled(int quiet)
{
    return !quiet && isatty(2);
}

void cli_progress(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "\r\033[K%s: ", cmd);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fflush(stderr);
}

void cli_progress_done(void)
{
    fputs("\r\033[K", stderr);
    fflush(stderr);
}

int cli_parse_double(const char *s, double *out)
{
    char *end;
    double v = strtod(s, &end);
    if (end == s || *end || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

int cli_parse_range(const char *s, double *lo, double *hi)
{
    char *end;
    errno = 0;
    *lo = strtod(s, &end);
    if (end == s || *end != ':')
        return -1;
    const char *t = end + 1;
    *hi = strtod(t, &end);
    if (end == t || *end || errno)
        return -1;
    return 0;
}

int cli_parse_list(const char *s, double *out, int cap)
{
    int n = 0;
    const char *p = s;
    while (*p) {
        char *end;
        double v = strtod(p, &end);
        if (end == p || n >= cap)
            return -1;
        out[n++] = v;
        if (*end == ',')
            end++;
        else if (*end)
            return -1;
        p = end;
    }
    return n;
}

FILE *cli_open_input(const char *cmd, const char *path)
{
    if (strcmp(path, "-") == 0)
        return stdin;
    FILE *fp = fopen(path, "rb");
    if (!fp)
        cli_error(cmd, "%s: cannot open: %s", path, strerror(errno));
    return fp;
}
