/* FRFs from real impact-hammer recordings (tests/data/impact-siso, pyFRF, LGPL-3.0): known
 * resonances and coherence, and hits spoiled on purpose rejected for the right reason. */
#include <complex.h>
#include <sndfile.h>
#include <string.h>

#include "ema_test.h"
#include "ema/campaign.h"
#include "ema/frf.h"
#include "ema/recording.h"

static char tmpdir[256];

static void write_wav(const char *path, const double *inter, size_t frames, int channels,
                      int fs)
{
    SF_INFO info;
    memset(&info, 0, sizeof info);
    info.samplerate = fs;
    info.channels = channels;
    info.format = SF_FORMAT_WAV | SF_FORMAT_FLOAT;
    SNDFILE *sf = sf_open(path, SFM_WRITE, &info);
    assert_non_null(sf);
    assert_int_equal(sf_writef_double(sf, inter, (sf_count_t)frames), (sf_count_t)frames);
    sf_close(sf);
}

static ema_recording *load(int k)
{
    char rel[64], path[512];
    snprintf(rel, sizeof rel, "impact-siso/impact_%d.wav", k);
    ema_recording *r = NULL;
    assert_int_equal(ema_recording_read(ema_test_data(path, sizeof path, rel), 0, &r, NULL),
                     EMA_OK);
    assert_int_equal(r->n_channels, 2);
    assert_int_equal(r->n_frames, 25600);
    assert_close(r->fs_hz, 25600, 0, 0);
    assert_true(r->is_float);
    return r;
}

/* Two recordings back to back in one file; spoil() may alter the second (deinterleaved). */
static void two_hit_file(const char *path, int a, int b, void (*spoil)(double *f, double *x,
                                                                     size_t n))
{
    ema_recording *ra = load(a), *rb = load(b);
    size_t n = ra->n_frames;
    double *f2 = malloc(n * sizeof *f2), *x2 = malloc(n * sizeof *x2);
    memcpy(f2, rb->data, n * sizeof *f2);
    memcpy(x2, rb->data + n, n * sizeof *x2);
    if (spoil)
        spoil(f2, x2, n);
    double *inter = malloc(4 * n * sizeof *inter);
    for (size_t k = 0; k < n; k++) {
        inter[2 * k] = ra->data[k];
        inter[2 * k + 1] = ra->data[n + k];
        inter[2 * (n + k)] = f2[k];
        inter[2 * (n + k) + 1] = x2[k];
    }
    write_wav(path, inter, 2 * n, 2, 25600);
    free(inter);
    free(f2);
    free(x2);
    ema_recording_free(ra);
    ema_recording_free(rb);
}

/* A second pulse 6 ms after the first at 40 % of its size. */
static void add_double_hit(double *f, double *x, size_t n)
{
    size_t d = (size_t)(0.006 * 25600);
    for (size_t k = n - 1; k >= d; k--)
        f[k] += 0.4 * f[k - d];
}

/* The response clipped at 50 % of its peak. */
static void clip_response(double *f, double *x, size_t n)
{
    double m = 0;
    for (size_t k = 0; k < n; k++)
        m = fmax(m, fabs(x[k]));
    for (size_t k = 0; k < n; k++)
        x[k] = fmax(-0.5 * m, fmin(0.5 * m, x[k]));
}

static void write_campaign_with(const char *path, const char *const *files, size_t n,
                                const char *processing)
{
    char data[512];
    ema_test_data(data, sizeof data, "impact-siso");
    FILE *fp = fopen(path, "w");
    assert_non_null(fp);
    fprintf(fp, "{\"format\": \"ema-campaign-1\", \"name\": \"impact-siso\", "
                "\"frf_type\": \"accelerance\",\n"
                " \"points\": [{\"node\": 1, \"label\": \"P\", \"direction\": \"+z\"}],\n"
                " \"channels\": [{\"channel\": 1, \"quantity\": \"force\", \"unit\": \"N\", "
                "\"scale\": 1.0},\n"
                "  {\"channel\": 2, \"quantity\": \"acceleration\", \"unit\": \"m/s^2\", "
                "\"node\": 1, \"scale\": 1.0}],\n"
                " \"recordings\": [");
    for (size_t i = 0; i < n; i++)
        fprintf(fp, "%s{\"file\": \"%s\", \"excitation_node\": 1}", i ? ", " : "", files[i]);
    fprintf(fp, "]%s%s}\n", processing[0] ? ",\n \"processing\": " : "", processing);
    fclose(fp);
}

static void write_campaign(const char *path, const char *const *files, size_t n)
{
    write_campaign_with(path, files, n, "{\"band_hz\": [100, 5000], \"estimator\": \"H1\"}");
}

/* The resonances known from an independent H1 estimate: true local maxima within 0.3 %, with
 * coherence above 0.99 around them. */
static void check_resonances(const ema_frf_set *set)
{
    /* resonances known from an independent H1 estimate */
    const double res[4] = {900, 2640, 3669, 3690};
    for (int r = 0; r < 4; r++) {
        size_t best = 0;
        double bm = 0;
        for (size_t k = 0; k < set->n_freq; k++) {
            double f = ema_frf_set_freq(set, k);
            if (fabs(f - res[r]) <= 0.004 * res[r] && cabs(set->h[k]) > bm)
                bm = cabs(set->h[k]), best = k;
        }
        /* a true local maximum, not the edge of the search window */
        assert_true(best > 0 && best + 1 < set->n_freq);
        assert_true(cabs(set->h[best]) > cabs(set->h[best - 1]));
        assert_true(cabs(set->h[best]) > cabs(set->h[best + 1]));
        double f = ema_frf_set_freq(set, best);
        print_message("# resonance near %.0f Hz: %.0f Hz, |H| = %.1f, coherence %.5f\n", res[r],
                      f, cabs(set->h[best]), set->coherence[best]);
        assert_close(f, res[r], 0.003, 0);
        for (long d = -2; d <= 2; d++)
            assert_true(set->coherence[best + d] > 0.99);
    }
}

static void known_resonances_and_coherence(void **state)
{
    (void)state;
    char files[5][512], camp[512];
    const char *fp[5];
    for (int k = 0; k < 5; k++) {
        char rel[64];
        snprintf(rel, sizeof rel, "impact-siso/impact_%d.wav", k + 1);
        ema_test_data(files[k], sizeof files[k], rel);
        fp[k] = files[k];
    }
    snprintf(camp, sizeof camp, "%s/clean.json", tmpdir);
    write_campaign(camp, fp, 5);
    ema_campaign *c;
    ema_error err;
    assert_int_equal(ema_campaign_read(camp, &c, &err), EMA_OK);
    ema_frf_set *set;
    ema_frf_report *rep;
    assert_int_equal(ema_frf_run(c, NULL, &set, &rep, &err), EMA_OK);
    assert_int_equal(set->n_frf, 1);
    assert_close(set->df_hz, 1.0, 1e-12, 0);
    assert_close(set->f0_hz, 100.0, 1e-12, 0);
    assert_close(set->band_drop_db, 0.0, 0, 0); /* the band was given */
    for (int k = 0; k < 5; k++) {
        assert_int_equal(rep->recordings[k].n_found, 1);
        assert_int_equal(rep->recordings[k].n_accepted, 1);
    }
    check_resonances(set);
    /* accelerance of a lightly damped mode: imaginary part dominates at the peak, positive */
    size_t k900 = 800;
    assert_true(cimag(set->h[k900]) > 0.9 * cabs(set->h[k900]));
    ema_frf_set_free(set);
    ema_frf_report_free(rep);
    ema_campaign_free(c);
}

/* Several recordings of one excitation node are summed in campaign order whatever the threads:
 * the FRFs and coherence of a campaign whose first recording holds six hits (the five recordings
 * and the first again, back to back) and then the five and four of them again are the same to
 * the bit with 1 to 4 threads, each run several times. The long first recording is finished
 * after the next ones: added in the order the workers finish, the sums would differ in their
 * last bits. */
static void same_sums_whatever_the_threads(void **state)
{
    (void)state;
    char files[5][512], camp[512], longf[512];
    const char *fp[10];
    ema_recording *r[5];
    for (int k = 0; k < 5; k++) {
        char rel[64];
        snprintf(rel, sizeof rel, "impact-siso/impact_%d.wav", k + 1);
        ema_test_data(files[k], sizeof files[k], rel);
        fp[1 + k] = files[k];
        if (k < 4)
            fp[6 + k] = files[k];
        r[k] = load(k + 1);
    }
    size_t n = r[0]->n_frames;
    double *inter = malloc(12 * n * sizeof *inter);
    assert_non_null(inter);
    for (int h = 0; h < 6; h++)
        for (size_t k = 0; k < n; k++) {
            inter[2 * (h * n + k)] = r[h % 5]->data[k];
            inter[2 * (h * n + k) + 1] = r[h % 5]->data[n + k];
        }
    snprintf(longf, sizeof longf, "%s/six-hits.wav", tmpdir);
    write_wav(longf, inter, 6 * n, 2, 25600);
    free(inter);
    for (int k = 0; k < 5; k++)
        ema_recording_free(r[k]);
    fp[0] = longf;
    snprintf(camp, sizeof camp, "%s/one-node.json", tmpdir);
    write_campaign(camp, fp, 10);
    ema_campaign *c;
    ema_error err;
    assert_int_equal(ema_campaign_read(camp, &c, &err), EMA_OK);
    ema_frf_run_options o;
    ema_frf_run_options_default(&o);
    o.n_threads = 1;
    ema_frf_set *ref;
    assert_int_equal(ema_frf_run(c, &o, &ref, NULL, &err), EMA_OK);
    size_t nv = ref->n_freq * ref->n_frf, differ = 0, runs = 0;
    for (int nt = 2; nt <= 4; nt++)
        for (int rep = 0; rep < 6; rep++) {
            o.n_threads = nt;
            ema_frf_set *set;
            assert_int_equal(ema_frf_run(c, &o, &set, NULL, &err), EMA_OK);
            assert_int_equal(set->n_freq * set->n_frf, nv);
            differ += memcmp(set->h, ref->h, nv * sizeof *set->h) != 0 ||
                      memcmp(set->coherence, ref->coherence, nv * sizeof *set->coherence) != 0;
            runs++;
            ema_frf_set_free(set);
        }
    print_message("# %zu runs with 2 to 4 threads, %zu differ from the run with one\n", runs,
                  differ);
    assert_int_equal(differ, 0);
    ema_frf_set_free(ref);
    ema_campaign_free(c);
}

static void spoiled_hits_rejected_with_reason(void **state)
{
    (void)state;
    char dbl[512], clp[512], camp[512];
    snprintf(dbl, sizeof dbl, "%s/double.wav", tmpdir);
    snprintf(clp, sizeof clp, "%s/clipped.wav", tmpdir);
    two_hit_file(dbl, 1, 2, add_double_hit);
    two_hit_file(clp, 3, 4, clip_response);
    const char *files[2] = {"double.wav", "clipped.wav"};
    snprintf(camp, sizeof camp, "%s/spoiled.json", tmpdir);
    write_campaign(camp, files, 2);
    ema_campaign *c;
    ema_error err;
    assert_int_equal(ema_campaign_read(camp, &c, &err), EMA_OK);
    ema_frf_set *set;
    ema_frf_report *rep;
    assert_int_equal(ema_frf_run(c, NULL, &set, &rep, &err), EMA_OK);
    const ema_frf_recording_report *d = &rep->recordings[0], *k = &rep->recordings[1];
    assert_int_equal(d->n_found, 2);
    assert_int_equal(d->n_accepted, 1);
    assert_int_equal(d->hits[0].verdict, EMA_HIT_OK);
    assert_int_equal(d->hits[1].verdict, EMA_HIT_DOUBLE);
    print_message("# %s\n", d->hits[1].reason);
    assert_non_null(strstr(d->hits[1].reason, "double hit"));
    assert_int_equal(k->n_found, 2);
    assert_int_equal(k->n_accepted, 1);
    assert_int_equal(k->hits[0].verdict, EMA_HIT_OK);
    assert_int_equal(k->hits[1].verdict, EMA_HIT_OVERLOAD);
    print_message("# %s\n", k->hits[1].reason);
    assert_non_null(strstr(k->hits[1].reason, "channel 2"));
    ema_frf_set_free(set);
    ema_frf_report_free(rep);
    ema_campaign_free(c);

    /* a recording whose only hits are spoiled is an error naming the file */
    ema_recording *r = load(5);
    size_t n = r->n_frames;
    double *inter = malloc(2 * n * sizeof *inter);
    add_double_hit(r->data, r->data + n, n);
    for (size_t q = 0; q < n; q++)
        inter[2 * q] = r->data[q], inter[2 * q + 1] = r->data[n + q];
    char only[512];
    snprintf(only, sizeof only, "%s/only-double.wav", tmpdir);
    write_wav(only, inter, n, 2, 25600);
    free(inter);
    ema_recording_free(r);
    const char *f1[1] = {"only-double.wav"};
    write_campaign(camp, f1, 1);
    assert_int_equal(ema_campaign_read(camp, &c, &err), EMA_OK);
    assert_int_equal(ema_frf_run(c, NULL, &set, &rep, &err), EMA_ENODATA);
    print_message("# %s\n", err.detail);
    assert_non_null(strstr(err.detail, "only-double.wav"));
    assert_non_null(strstr(err.detail, "double hit"));
    assert_null(set);
    ema_frf_report_free(rep);
    ema_campaign_free(c);
}

/* An offset on the response channel (20 % of its peak, as a drifting charge amplifier leaves):
 * removed with the mean before the pulse, so that the FRFs equal those of the clean recording,
 * also under an exponential window (which would turn a kept offset into a spectrum). */
static void response_offset_is_removed(void **state)
{
    (void)state;
    ema_recording *r = load(2);
    size_t n = r->n_frames;
    double peak = 0;
    for (size_t k = 0; k < n; k++)
        peak = fmax(peak, fabs(r->data[n + k]));
    double *inter = malloc(2 * n * sizeof *inter);
    char clean[512], off[512], camp[512];
    snprintf(clean, sizeof clean, "%s/clean2.wav", tmpdir);
    snprintf(off, sizeof off, "%s/offset2.wav", tmpdir);
    for (int with = 0; with < 2; with++) {
        for (size_t k = 0; k < n; k++)
            inter[2 * k] = r->data[k], inter[2 * k + 1] = r->data[n + k] + with * 0.2 * peak;
        write_wav(with ? off : clean, inter, n, 2, 25600);
    }
    free(inter);
    ema_recording_free(r);
    ema_frf_set *set[2];
    for (int with = 0; with < 2; with++) {
        const char *f1[1] = {with ? "offset2.wav" : "clean2.wav"};
        snprintf(camp, sizeof camp, "%s/offset.json", tmpdir);
        write_campaign(camp, f1, 1);
        /* the same campaign with an exponential window ending at 5 % */
        FILE *fp = fopen(camp, "r+");
        assert_non_null(fp);
        char text[4096];
        size_t len = fread(text, 1, sizeof text - 1, fp);
        text[len] = '\0';
        char *e = strstr(text, "\"estimator\": \"H1\"");
        assert_non_null(e);
        char tail[512];
        snprintf(tail, sizeof tail, "\"estimator\": \"H1\", \"exp_window_end\": 0.05}}\n");
        strcpy(e, tail);
        rewind(fp);
        fputs(text, fp);
        fclose(fp);
        ema_campaign *c;
        ema_frf_report *rep;
        ema_error err;
        assert_int_equal(ema_campaign_read(camp, &c, &err), EMA_OK);
        assert_int_equal(ema_frf_run(c, NULL, &set[with], &rep, &err), EMA_OK);
        assert_int_equal(rep->recordings[0].n_accepted, 1);
        assert_true(set[with]->exp_window_tau_s > 0);
        ema_frf_report_free(rep);
        ema_campaign_free(c);
    }
    assert_int_equal(set[0]->n_freq, set[1]->n_freq);
    double dmax = 0, hmax = 0;
    for (size_t k = 0; k < set[0]->n_freq; k++) {
        dmax = fmax(dmax, cabs(set[1]->h[k] - set[0]->h[k]));
        hmax = fmax(hmax, cabs(set[0]->h[k]));
    }
    print_message("# offset of 20 %% of the response peak: largest FRF change %.3g of the peak\n",
                  dmax / hmax);
    assert_true(dmax <= 1e-6 * hmax); /* the float samples round the offset: 6e-9 */
    ema_frf_set_free(set[0]);
    ema_frf_set_free(set[1]);
}

/* The same five recordings with no processing block: the band comes from their force spectrum.
 * Independent reference: the force spectrum computed here by direct summation over each pulse
 * (offset before it removed, 2.7 ms after the peak, no window), averaged over the hits after
 * normalising each to its 0 Hz value; and the README's pulse length, 0.16 to 0.2 ms, whose
 * half-sine would be 20 dB down between 1.3 / 0.2 ms and 1.3 / 0.16 ms. */
static void defaults_from_the_data(void **state)
{
    (void)state;
    char files[5][512], camp[512];
    const char *fp[5];
    for (int k = 0; k < 5; k++) {
        char rel[64];
        snprintf(rel, sizeof rel, "impact-siso/impact_%d.wav", k + 1);
        ema_test_data(files[k], sizeof files[k], rel);
        fp[k] = files[k];
    }
    snprintf(camp, sizeof camp, "%s/defaults.json", tmpdir);
    write_campaign_with(camp, fp, 5, "");
    ema_campaign *c;
    ema_error err;
    assert_int_equal(ema_campaign_read(camp, &c, &err), EMA_OK);
    ema_frf_set *set;
    ema_frf_report *rep;
    if (ema_frf_run(c, NULL, &set, &rep, &err) != EMA_OK)
        fail_msg("%s", err.detail);
    for (int k = 0; k < 5; k++) {
        assert_true(rep->recordings[k].read);
        assert_int_equal(rep->recordings[k].n_found, 1);
        assert_int_equal(rep->recordings[k].n_accepted, 1);
    }
    /* one hit per 1 s recording near its start: the block is the recording, 25600 = 2^10 5^2 */
    assert_int_equal(rep->block_len, 25600);
    assert_close(set->df_hz, 1.0, 1e-12, 0);
    assert_close(rep->exp_tau_s, 0.0, 0, 0); /* decays to 0.3 % (README) */
    /* the reference force spectrum */
    const double lim = 0.01; /* 20 dB in power */
    double *mean = calloc(10001, sizeof *mean);
    assert_non_null(mean);
    for (int k = 0; k < 5; k++) {
        ema_recording *r = load(k + 1);
        const double *f = r->data;
        size_t peak = 0;
        for (size_t q = 0; q < 200; q++)
            if (fabs(f[q]) > fabs(f[peak]))
                peak = q;
        size_t start = peak;
        while (start > 0 && fabs(f[start - 1]) >= 0.02 * fabs(f[peak]))
            start--;
        double off = 0;
        for (size_t q = 0; q < start; q++)
            off += f[q];
        off = start ? off / (double)start : 0.0;
        size_t stop = peak + (size_t)(0.0027 * 25600);
        double f0 = 0;
        for (size_t q = 0; q < stop; q++)
            f0 += f[q] - off;
        for (int line = 0; line <= 10000; line++) {
            double complex s = 0;
            for (size_t q = 0; q < stop; q++)
                s += (f[q] - off) * cexp(-2.0 * I * M_PI * line * (double)q / 25600.0);
            mean[line] += creal(s * conj(s)) / (f0 * f0) / 5.0;
        }
        ema_recording_free(r);
    }
    int cross = 10001;
    for (int line = 1; line <= 10000; line++)
        if (mean[line] < lim) {
            cross = line;
            break;
        }
    free(mean);
    print_message("# band 0-%g Hz from the data (%.2f dB at its edge); the reference spectrum is "
                  "20 dB down at %d Hz\n", rep->band_hi_hz, rep->band_edge_db, cross);
    assert_true(rep->band_from_data);
    assert_close(set->band_drop_db, 20.0, 0, 0);
    assert_close(rep->band_hi_hz, cross - 1, 0.005, 0);
    assert_true(rep->band_hi_hz > 1.3 / 0.2e-3 && rep->band_hi_hz < 1.3 / 0.16e-3);
    assert_close(ema_frf_set_freq(set, set->n_freq - 1), rep->band_hi_hz, 0, 1e-9);
    check_resonances(set);
    ema_frf_set_free(set);
    ema_frf_report_free(rep);
    ema_campaign_free(c);

    /* a band the pulse cannot fill: every recording rejected for it, and every one examined */
    write_campaign_with(camp, fp, 5, "{\"band_hz\": [100, 10000]}");
    assert_int_equal(ema_campaign_read(camp, &c, &err), EMA_OK);
    assert_int_equal(ema_frf_run(c, NULL, &set, &rep, &err), EMA_ENODATA);
    print_message("# %s\n", err.detail);
    assert_non_null(strstr(err.detail, "impact_1.wav: no accepted hit"));
    assert_non_null(strstr(err.detail, "4 more recordings"));
    for (int k = 0; k < 5; k++) {
        assert_true(rep->recordings[k].read);
        assert_int_equal(rep->recordings[k].n_found, 1);
        assert_int_equal(rep->recordings[k].hits[0].verdict, EMA_HIT_PULSE_TOO_LONG);
    }
    ema_frf_report_free(rep);
    ema_campaign_free(c);
}

static int setup(void **state)
{
    (void)state;
    return ema_test_tmpdir(tmpdir, sizeof tmpdir) ? 0 : -1;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(known_resonances_and_coherence),
        cmocka_unit_test(same_sums_whatever_the_threads),
        cmocka_unit_test(spoiled_hits_rejected_with_reason),
        cmocka_unit_test(response_offset_is_removed),
        cmocka_unit_test(defaults_from_the_data),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
