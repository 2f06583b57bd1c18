/* ema: the command-line front end. Dispatches `ema <cmd> ...` to one file per subcommand. */
#include <stdio.h>
#include <string.h>

#include "cli.h"

typedef struct {
    const char *name;
    int (*run)(int, char **);
    const char *summary;
} command;

static const command commands[] = {
#ifdef EMA_HAVE_CMD_FRF
    {"frf", cmd_frf, "FRFs (H1/H2/Hv, coherence) from hammer recordings described by a campaign"},
#endif
#ifdef EMA_HAVE_CMD_MODES
    {"modes", cmd_modes, "modal parameters from FRFs: LSCE or pLSCF, stabilization, LSFD shapes"},
#endif
#ifdef EMA_HAVE_CMD_SYNTH
    {"synth", cmd_synth, "FRFs synthesised from modes, and their error against measured FRFs"},
#endif
#ifdef EMA_HAVE_CMD_MAC
    {"mac", cmd_mac, "MAC/AutoMAC tables, mode pairing and COMAC"},
#endif
#ifdef EMA_HAVE_CMD_TIRE
    {"tire", cmd_tire, "the in-plane tire model: predict, frf, fit"},
#endif
#ifdef EMA_HAVE_CMD_SIMULATE
    {"simulate", cmd_simulate, "a virtual rim-fixed hammer test of the tire model"},
#endif
#ifdef EMA_HAVE_CMD_DIAGNOSE
    {"diagnose", cmd_diagnose, "what the tire model misses, its cause and the gain of fixing it"},
#endif
#ifdef EMA_HAVE_CMD_REPORT
    {"report", cmd_report, "the whole chain on a campaign, as an HTML report"},
#endif
    {NULL, NULL, NULL},
};

static void usage(FILE *out)
{
    fprintf(out, "Usage: ema COMMAND [OPTIONS] ...\n"
                 "Experimental modal analysis toolkit with an in-plane tire model.\n\n"
                 "Commands:\n");
    for (size_t i = 0; commands[i].name; i++)
        fprintf(out, "  %-10s %s\n", commands[i].name, commands[i].summary);
    fprintf(out, "\n'ema COMMAND --help' documents each command.\n"
                 "  --help       this text\n  --version    print the version\n");
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return EXIT_USAGE;
    }
    if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0) {
        usage(stdout);
        return 0;
    }
    if (strcmp(argv[1], "--version") == 0) {
        printf("ema %s\n", ema_version());
        return 0;
    }
    for (size_t i = 0; commands[i].name; i++)
        if (strcmp(argv[1], commands[i].name) == 0) {
            int rc = commands[i].run(argc - 1, argv + 1);
            if (rc == EXIT_RUNTIME)
                cli_discard_outputs();
            return rc;
        }
    fprintf(stderr, "ema: '%s' is not a command. See 'ema --help'.\n", argv[1]);
    return EXIT_USAGE;
}
