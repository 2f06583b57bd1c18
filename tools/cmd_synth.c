/* ema synth: FRFs synthesised from an ema-modes-1 file on the axis and DOFs of a measured FRF set,
 * with the error per FRF in the band (relative L2 in % and dB, FRAC). */
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "ema/uff.h"

#define CMD "synth"

static void usage(FILE *out)
{
    fprintf(out,
            "Usage: ema synth MODES.json FRF.uff [-o SYNTH.uff] [OPTIONS]\n"
            "Synthesise FRFs from modes and print their error against the measured FRFs.\n\n"
            "  -o, --output FILE   write the synthesised FRFs as UFF 58\n"
            "      --modes LIST    use only these modes (1-based: 1-8 or 1,3,5-7)\n"
            "      --band LO:HI    band of the error, Hz (default: the modes' band)\n"
            "      --fit-residuals add lower and upper residuals fitted to the measured FRFs\n"
            "                      with the modes held fixed\n"
            "  -q, --quiet         no table\n"
            "  -h, --help          this text\n");
}

/* Parse "1-8,10" into flags over n modes; returns 0 on success. */
static int parse_modes(const char *s, int *use, size_t n)
{
    memset(use, 0, n * sizeof *use);
    const char *p = s;
    while (*p) {
        char *end;
        long a = strtol(p, &end, 10), b;
        if (end == p)
            return -1;
        b = a;
        if (*end == '-') {
            p = end + 1;
            b = strtol(p, &end, 10);
            if (end == p)
                return -1;
        }
        if (a < 1 || b < a || (size_t)b > n)
            return -1;
        for (long k = a; k <= b; k++)
            use[k - 1] = 1;
        if (*end == ',')
            end++;
        else if (*end)
            return -1;
        p = end;
    }
    return 0;
}

int cmd_synth(int argc, char **argv)
{
    static const struct option opts[] = {
        {"output", required_argument, NULL, 'o'}, {"modes", required_argument, NULL, 'm'},
        {"band", required_argument, NULL, 'b'},   {"fit-residuals", no_argument, NULL, 'R'},
        {"quiet", no_argument, NULL, 'q'},        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0}};
    const char *out = NULL, *list = NULL;
    double band[2] = {0, 0};
    int quiet = 0, fit_res = 0, c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:qh", opts, NULL)) != -1) {
        switch (c) {
        case 'o': out = optarg; break;
        case 'm': list = optarg; break;
        case 'b':
            if (cli_parse_range(optarg, &band[0], &band[1]) || !(band[0] >= 0) ||
                !(band[1] > band[0]))
                return cli_usage(CMD, "--band %s: expected LO:HI in Hz with 0 <= LO < HI", optarg);
            break;
        case 'R': fit_res = 1; break;
        case 'q': quiet = 1; break;
        case 'h': usage(stdout); return 0;
        default: return cli_usage(CMD, "unknown option");
        }
    }
    if (optind != argc - 2)
        return cli_usage(CMD, "expected MODES.json and FRF.uff");
    const char *mpath = argv[optind], *fpath = argv[optind + 1];
    ema_error err;
    ema_error_clear(&err);
    ema_mode_set *ms = NULL;
    ema_frf_set *meas = NULL, *syn = NULL;
    double *lower = NULL, *upper = NULL;
    int *use = NULL, rc = EXIT_RUNTIME;
    if (ema_modes_read(mpath, &ms, &err) || cli_read_frf_set(CMD, fpath, &meas, &err))
        goto fail;
    if (ms->n_modes == 0) {
        cli_error(CMD, "%s: no mode", mpath);
        goto done;
    }
    use = calloc(ms->n_modes, sizeof *use);
    if (!use) {
        err.status = EMA_ENOMEM;
        snprintf(err.detail, sizeof err.detail, "out of memory");
        goto fail;
    }
    for (size_t r = 0; r < ms->n_modes; r++)
        use[r] = 1;
    if (list && parse_modes(list, use, ms->n_modes)) {
        rc = cli_usage(CMD, "--modes %s: expected 1-based mode numbers up to %zu (1-8,10)", list,
                       ms->n_modes);
        goto done;
    }
    if (band[0] == 0 && band[1] == 0 && ms->band_hz[1] > ms->band_hz[0]) {
        band[0] = ms->band_hz[0];
        band[1] = ms->band_hz[1];
    }
    if (ema_synth_frf(ms, use, meas, NULL, NULL, &syn, &err)) {
        cli_prefix_error(&err, mpath);
        goto fail;
    }
    if (fit_res) {
        /* Residuals with the modes fixed: least squares on the misfit of the modal synthesis. */
        lower = calloc(meas->n_frf, sizeof *lower);
        upper = calloc(meas->n_frf, sizeof *upper);
        if (!lower || !upper) {
            err.status = EMA_ENOMEM;
            snprintf(err.detail, sizeof err.detail, "out of memory");
            goto fail;
        }
        if (ema_synth_fit_residuals(meas, syn, band, lower, upper, &err)) {
            cli_prefix_error(&err, fpath);
            goto fail;
        }
        ema_frf_set_free(syn);
        syn = NULL;
        if (ema_synth_frf(ms, use, meas, lower, upper, &syn, &err))
            goto fail;
    }
    if (!quiet)
        printf("%-5s %-8s %-8s %10s %9s %8s\n", "frf", "response", "reference", "error_pct",
               "error_db", "frac");
    double worst = 0;
    for (size_t i = 0; i < meas->n_frf; i++) {
        double l2, frac;
        if (ema_synth_error(meas, syn, i, band, &l2, &frac, &err))
            goto fail;
        if (l2 > worst)
            worst = l2;
        if (!quiet)
            printf("%-5zu %-8d %-9d %10.2f %9.2f %8.4f\n", i + 1, meas->resp_node[i],
                   meas->ref_node[i], 100 * l2, 20 * log10(l2 > 0 ? l2 : 1e-300), frac);
    }
    if (!quiet)
        printf("# band %g to %g Hz, worst error %.2f %%\n", band[0], band[1], 100 * worst);
    if (out) {
        cli_register_output(out);
        if (ema_uff_write_frf_set(out, syn, 0, &err))
            goto fail;
    }
    rc = 0;
    goto done;
fail:
    rc = cli_fail(CMD, &err);
done:
    free(use);
    free(lower);
    free(upper);
    ema_frf_set_free(syn);
    ema_frf_set_free(meas);
    ema_mode_set_free(ms);
    return rc;
}
