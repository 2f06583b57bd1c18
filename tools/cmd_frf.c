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
           "long for a band given, hits that come while the responses still move and responses\n"
           "that have not decayed, applies the force and exponential windows, and averages H1,\n"
           "H2 or Hv with coherence over the accepted hits of each excitation node. Writes one\n"
           "UFF dataset 58 per (response, excitation) pair (function type 4) and one coherence\n"
           "dataset (function type 6) per pair.\n\n"
           "Settings the campaign's processing block leaves out are chosen from the data and\n"
           "printed on stderr: the block length (FFT-friendly, with its line spacing), the\n"
           "exponential window (none when the responses decay in the block) and the band (up\n"
           "to where the averaged force spectrum is pulse_drop_db, 20 dB, below its 0 Hz level,\n"
           "at most fs/2.56).\n\n"
           "Options:\n"
           "  -o, --output FILE      UFF output ('-' for stdout)\n"
           "      --estimator E      H1, H2 or Hv (default: the campaign's, else H1)\n"
           "      --binary           write 58b binary datasets instead of ASCII 58\n"
           "      --full-band        keep every line from 0 Hz to Nyquist, not only the band\n"
           "      --csv DIR          also write DIR/FRF_<resp>_<ref>.csv\n"
           "                         (frequency_hz,real,imag,coherence)\n"
           "  -j, --threads N        worker threads (default: one per core)\n"
           "  -q, --quiet            no table, no progress, no lines about the settings chosen\n"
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

/* "2^4 3 5 7^2" */
static void factors(char *buf, size_t cap, size_t n)
{
    static const size_t primes[4] = {2, 3, 5, 7};
    buf[0] = '\0';
    for (int i = 0; i < 4; i++) {
        int e = 0;
        while (n > 1 && n % primes[i] == 0)
            n /= primes[i], e++;
        size_t l = strlen(buf);
        if (e == 1)
            snprintf(buf + l, cap - l, "%s%zu", l ? " " : "", primes[i]);
        else if (e > 1)
            snprintf(buf + l, cap - l, "%s%zu^%d", l ? " " : "", primes[i], e);
    }
    if (n > 1) {
        size_t l = strlen(buf);
        snprintf(buf + l, cap - l, "%s%zu", l ? " " : "", n);
    }
}

/* How the settings the campaign left out were chosen (stderr). */
static void print_choices(const ema_campaign *c, const ema_frf_report *rep)
{
    if (rep->block_len == 0)
        return;
    if (rep->block_from_data) {
        char f[64];
        factors(f, sizeof f, rep->block_len);
        fprintf(stderr,
                "ema %s: block %zu frames = %.4f s (%s: the largest FFT-friendly length within "
                "the %zu frames that fit every hit of %s), line spacing %.6g Hz\n",
                CMD, rep->block_len, rep->block_s, f, rep->block_room,
                c->recordings[0].file_given, rep->df_hz);
    }
    if (rep->exp_window_from_data && rep->exp_tau_s > 0)
        fprintf(stderr,
                "ema %s: responses of %s not decayed by the block end (response %d: last 5 %% at "
                "%.1f %% of its peak, limit %.1f %%): exponential window to %.4g at the block "
                "end, tau %.4g s, adding the damping ratio 1/(2 pi f tau) (%.3f %% at 50 Hz), "
                "recorded in the UFF and removed by ema modes\n",
                CMD, c->recordings[0].file_given, rep->tail_worst_resp, 100.0 * rep->tail_worst,
                100.0 * c->processing.decay_limit, rep->exp_window_end, rep->exp_tau_s,
                100.0 / (2.0 * M_PI * 50.0 * rep->exp_tau_s));
    if (rep->band_from_data && rep->band_hi_hz > 0) {
        if (isnan(rep->band_drop_hz))
            fprintf(stderr,
                    "ema %s: band %g-%g Hz (fs/2.56): the averaged force spectrum stays within "
                    "%g dB of its 0 Hz level up to there (%.1f dB at the edge)\n",
                    CMD, rep->band_lo_hz, rep->band_hi_hz, rep->pulse_drop_db, rep->band_edge_db);
        else
            fprintf(stderr,
                    "ema %s: band %g-%g Hz from the data: the averaged force spectrum falls more "
                    "than %g dB below its 0 Hz level at %g Hz (fs/2.56 = %g Hz); "
                    "processing.band_hz sets the band\n",
                    CMD, rep->band_lo_hz, rep->band_hi_hz, rep->pulse_drop_db, rep->band_drop_hz,
                    rep->band_limit_hz);
    }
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
        if (!r->read) {
            printf("%-24s %5s %6s %8s ", c->recordings[i].file_given, "-", "-", "-");
            for (size_t j = 0; j < nr; j++)
                printf(" %-8s", "-");
            printf("  not examined (the run stopped on an error)\n");
            continue;
        }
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
    printf("sample rate %g Hz, block %.4f s (%zu frames%s), line spacing %.6g Hz, force window "
           "%.4f s\n",
           rep->fs_hz, rep->block_s, rep->block_len, rep->block_from_data ? ", from the data" : "",
           rep->df_hz, rep->force_window_s);
    if (rep->band_hi_hz > 0) {
        if (rep->band_from_data)
            printf("band %g-%g Hz from the data (the averaged force spectrum within %g dB of its "
                   "0 Hz level; %.1f dB at %g Hz)\n",
                   rep->band_lo_hz, rep->band_hi_hz, rep->pulse_drop_db, rep->band_edge_db,
                   rep->band_hi_hz);
        else
            printf("band %g-%g Hz (processing.band_hz)\n", rep->band_lo_hz, rep->band_hi_hz);
    }
    if (rep->exp_tau_s > 0)
        printf("exponential window to %.4g at the block end%s, time constant %.6g s (added "
               "damping ratio 1/(tau*omega), recorded in the UFF header and removed by ema "
               "modes)\n",
               rep->exp_window_end, rep->exp_window_from_data ? " (from the data)" : "",
               rep->exp_tau_s);
    else
        printf("no exponential window%s\n",
               rep->exp_window_from_data ? " (the responses decay within the block)" : "");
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
    if (rep && !quiet && st == EMA_OK)
        print_choices(camp, rep);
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
