/* ema frf: FRFs from the hammer recordings of a campaign, written as UFF 58/58b. */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "ema/campaign.h"
#include "ema/frf.h"
#include "ema/uff.h"

static const char *const CMD = "frf";

static void help(void)
{
    printf("Usage: ema frf CAMPAIGN.json -o FRF.uff [options]\n"
           "FRFs from the hammer recordings described by an ema-campaign-1 file.\n\n"
           "Finds the hits on the force channel, rejects double hits, overloads, pulses too\n"
           "long for the band and responses that have not decayed, applies the force and\n"
           "exponential windows, and averages H1, H2 or Hv with coherence over the accepted\n"
           "hits of each excitation node. Writes one UFF dataset 58 per (response, excitation)\n"
           "pair (function type 4) and one coherence dataset (function type 6) per pair.\n\n"
           "Options:\n"
           "  -o, --output FILE      UFF output ('-' for stdout)\n"
           "      --estimator E      H1, H2 or Hv (default: the campaign's, else H1)\n"
           "      --binary           write 58b binary datasets instead of ASCII 58\n"
           "      --full-band        keep every line from 0 Hz to Nyquist, not only the band\n"
           "      --csv DIR          also write DIR/FRF_<resp>_<ref>.csv\n"
           "                         (frequency_hz,real,imag,coherence)\n"
           "  -j, --threads N        worker threads (default: one per core)\n"
           "  -q, --quiet            no table, no progress\n"
           "  -h, --help             this text\n\n"
           "The table lists per recording the hits found, accepted and rejected (with reasons)\n"
           "and the smallest coherence in the band. Exit status: 0 ok, 1 runtime error, 2 usage.\n");
}

static void progress(void *ctx, size_t done, size_t total)
{
    (void)ctx;
    cli_progress(CMD, "recording %zu of %zu (%.0f %%)", done, total,
                 100.0 * (double)done / (double)total);
}

static int write_csv(const char *dir, const ema_frf_set *set)
{
    if (mkdir(dir, 0777) != 0 && errno != EEXIST) {
        cli_error(CMD, "%s: cannot create folder: %s", dir, strerror(errno));
        return EXIT_RUNTIME;
    }
    for (size_t i = 0; i < set->n_frf; i++) {
        char path[4400];
        snprintf(path, sizeof path, "%s/FRF_%d_%d.csv", dir, set->resp_node[i], set->ref_node[i]);
        cli_register_output(path);
        ema_outfile of;
        ema_error err;
        if (ema_outfile_open(&of, path, &err))
            return cli_fail(CMD, &err);
        fprintf(of.fp, "frequency_hz,real,imag,coherence\n");
        for (size_t k = 0; k < set->n_freq; k++) {
            double complex h = set->h[k + i * set->n_freq];
            fprintf(of.fp, "%.10g,%.12g,%.12g,%.8f\n", ema_frf_set_freq(set, k), creal(h),
                    cimag(h), set->coherence ? set->coherence[k + i * set->n_freq] : 1.0);
        }
        if (ema_outfile_commit(&of, &err))
            return cli_fail(CMD, &err);
    }
    return 0;
}

static void print_table(const ema_campaign *c, const ema_frf_report *rep)
{
    size_t nr = c->n_channels - 1 < 16 ? c->n_channels - 1 : 16;
    printf("%-24s %5s %6s %8s ", "recording", "found", "accept", "rejected");
    for (size_t i = 0, j = 0; i < c->n_channels && j < nr; i++) {
        if (i == c->force_index)
            continue;
        const ema_point *p = ema_campaign_point(c, c->channels[i].node);
        char head[40];
        snprintf(head, sizeof head, "coh %s", p && p->label[0] ? p->label : "?");
        printf(" %-8.8s", head);
        j++;
    }
    printf("  rejections\n");
    for (size_t i = 0; i < rep->n_recordings; i++) {
        const ema_frf_recording_report *r = &rep->recordings[i];
        printf("%-24s %5zu %6zu %8zu ", c->recordings[i].file_given, r->n_found, r->n_accepted,
               r->n_found - r->n_accepted);
        for (size_t j = 0; j < nr; j++) {
            if (isnan(r->min_coherence_resp[j]))
                printf(" %-8s", "-");
            else
                printf(" %-8.4f", r->min_coherence_resp[j]);
        }
        const char *sep = "  ";
        for (size_t h = 0; h < r->n_hits; h++)
            if (r->hits[h].verdict != EMA_HIT_OK) {
                printf("%shit %zu: %s", sep, h + 1, r->hits[h].reason);
                sep = "; ";
            }
        printf("\n");
    }
    printf("coh X: smallest coherence in the band of the averaged FRFs at response X\n");
    printf("sample rate %g Hz, block %.4f s, line spacing %.6g Hz, force window %.4f s\n",
           rep->fs_hz, rep->block_s, rep->df_hz, rep->force_window_s);
    if (rep->exp_tau_s > 0)
        printf("exponential window time constant %.6g s (added damping ratio 1/(tau*omega), "
               "recorded in the UFF header and removed by ema modes)\n",
               rep->exp_tau_s);
    else
        printf("no exponential window\n");
}

int cmd_frf(int argc, char **argv)
{
    static const struct option opts[] = {
        {"output", required_argument, NULL, 'o'},
        {"estimator", required_argument, NULL, 'e'},
        {"binary", no_argument, NULL, 'b'},
        {"full-band", no_argument, NULL, 'F'},
        {"csv", required_argument, NULL, 'c'},
        {"threads", required_argument, NULL, 'j'},
        {"quiet", no_argument, NULL, 'q'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *out = NULL, *csv = NULL;
    int binary = 0, quiet = 0;
    ema_frf_run_options ro;
    ema_frf_run_options_default(&ro);
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:j:qh", opts, NULL)) != -1) {
        switch (c) {
        case 'o': out = optarg; break;
        case 'e': {
            ema_estimator e;
            if (ema_estimator_parse(optarg, &e) != 0)
                return cli_usage(CMD, "--estimator %s: expected H1, H2 or Hv", optarg);
            ro.estimator = (int)e;
            break;
        }
        case 'b': binary = 1; break;
        case 'F': ro.full_band = 1; break;
        case 'c': csv = optarg; break;
        case 'j': {
            char *end;
            long n = strtol(optarg, &end, 10);
            if (*end || n < 1 || n > 64)
                return cli_usage(CMD, "--threads %s: expected 1 to 64", optarg);
            ro.n_threads = (int)n;
            break;
        }
        case 'q': quiet = 1; break;
        case 'h': help(); return 0;
        default: return cli_usage(CMD, "unknown option");
        }
    }
    if (optind != argc - 1)
        return cli_usage(CMD, "expected one campaign file");
    if (!out)
        return cli_usage(CMD, "missing -o FRF.uff");
    const char *path = argv[optind];
    cli_register_output(out);
    ema_error err;
    ema_error_clear(&err);
    ema_campaign *camp = NULL;
    if (ema_campaign_read(path, &camp, &err))
        return cli_fail(CMD, &err);
    if (cli_progress_enabled(quiet))
        ro.progress = progress;
    ema_frf_set *set = NULL;
    ema_frf_report *rep = NULL;
    ema_status st = ema_frf_run(camp, &ro, &set, &rep, &err);
    if (ro.progress)
        cli_progress_done();
    int rc = 0;
    if (st) {
        if (rep && !quiet && st == EMA_ENODATA)
            print_table(camp, rep);
        rc = cli_fail(CMD, &err);
        goto done;
    }
    if (ema_uff_write_frf_set(out, set, binary, &err)) {
        rc = cli_fail(CMD, &err);
        goto done;
    }
    if (csv && (rc = write_csv(csv, set)))
        goto done;
    if (!quiet && strcmp(out, "-") != 0)
        print_table(camp, rep);
done:
    ema_frf_set_free(set);
    ema_frf_report_free(rep);
    ema_campaign_free(camp);
    return rc;
}
