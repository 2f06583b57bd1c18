/* FRF screening: zero and constant FRFs, the roughness of white noise against its closed form
 * (with and without an exponential window), the coherence rule, real FRFs that must stay live
 * and a real microphone's noise that must not. */
#include <complex.h>
#include <sndfile.h>
#include <string.h>
#include <unistd.h>

#include "ema_test.h"
#include "ema.h"

#define TWO_PI 6.283185307179586

static char tmpdir[256];

static int setup(void **state)
{
    (void)state;
    return ema_test_tmpdir(tmpdir, sizeof tmpdir) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    rmdir(tmpdir);
    return 0;
}

/* Accelerance of three modes (55, 131, 263 Hz, 2 % damping) between two points. */
static double complex modal_frf(double f_hz, double scale)
{
    static const double fr[3] = {55.3, 131.7, 263.2}, a[3] = {1.0, -0.6, 0.8};
    double complex iw = I * TWO_PI * f_hz, h = 0;
    for (int r = 0; r < 3; r++) {
        double wr = TWO_PI * fr[r];
        h += a[r] / (wr * wr + 2 * 0.02 * wr * iw + iw * iw);
    }
    return scale * iw * iw * h;
}

static ema_frf_set *make_set(size_t n_freq, size_t n_frf, int coh)
{
    ema_frf_set *s;
    assert_int_equal(ema_frf_set_alloc(&s, n_freq, n_frf, coh, NULL), EMA_OK);
    s->f0_hz = 0;
    s->df_hz = 0.25;
    s->type = EMA_FRF_ACCELERANCE;
    for (size_t i = 0; i < n_frf; i++) {
        s->resp_node[i] = (int)i + 1;
        s->ref_node[i] = 1;
        s->resp_dir[i] = s->ref_dir[i] = EMA_DIR_RADIAL;
    }
    return s;
}

static void zero_constant_and_live(void **state)
{
    (void)state;
    ema_frf_set *s = make_set(1201, 4, 0);
    for (size_t k = 0; k < s->n_freq; k++) {
        double f = ema_frf_set_freq(s, k);
        s->h[k] = modal_frf(f, 1.0);
        s->h[k + 1 * s->n_freq] = 0;
        s->h[k + 2 * s->n_freq] = 0.37 - 0.21 * I;
        s->h[k + 3 * s->n_freq] = 1e-15 * modal_frf(f, 1.0); /* numerically zero */
    }
    ema_screen_entry e[4];
    ema_error err;
    assert_int_equal(ema_screen_frfs(s, NULL, NULL, e, &err), EMA_OK);
    assert_int_equal(e[0].verdict, EMA_FRF_LIVE);
    assert_int_equal(e[1].verdict, EMA_FRF_ZERO);
    assert_int_equal(e[2].verdict, EMA_FRF_CONSTANT);
    assert_int_equal(e[3].verdict, EMA_FRF_ZERO);
    assert_true(e[0].roughness < 0.01);
    assert_close(e[0].level_db, 0, 0, 1e-12);
    assert_true(isinf(e[1].level_db));
    assert_true(isnan(e[0].median_coherence));
    assert_string_equal(ema_frf_verdict_name(e[2].verdict), "constant");
    /* a band where the FRF is live */
    double band[2] = {100, 200};
    assert_int_equal(ema_screen_frfs(s, band, NULL, e, &err), EMA_OK);
    assert_int_equal(e[0].verdict, EMA_FRF_LIVE);
    /* limits out of range */
    ema_screen_config c = ema_screen_config_default();
    c.max_roughness = 0;
    assert_int_equal(ema_screen_frfs(s, NULL, &c, e, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "roughness"));
    ema_frf_set_free(s);
}

/* White complex noise: E|d2 N|^2 = 6 E|N|^2, and for exponentials (|N|^2 of complex Gaussian
 * noise) the ratio of medians is that of means: roughness 1. A smooth FRF with noise 20 dB
 * below its RMS stays live. */
static void white_noise_has_roughness_one(void **state)
{
    (void)state;
    const size_t nl = 2001, nf = 6;
    ema_frf_set *s = make_set(nl, nf, 0);
    uint64_t seed = 0x9e3779b97f4a7c15ULL;
    double rms = 0;
    for (size_t k = 0; k < nl; k++)
        rms += pow(cabs(modal_frf(ema_frf_set_freq(s, k), 1.0)), 2);
    rms = sqrt(rms / (double)nl);
    for (size_t i = 0; i < nf; i++)
        for (size_t k = 0; k < nl; k++) {
            double complex n = ema_test_randn(&seed) + I * ema_test_randn(&seed);
            s->h[k + i * nl] = i < 4 ? 2.7e-3 * n
                                     : modal_frf(ema_frf_set_freq(s, k), 1.0) +
                                           0.1 * rms / sqrt(2.0) * n;
        }
    ema_screen_entry e[6];
    assert_int_equal(ema_screen_frfs(s, NULL, NULL, e, NULL), EMA_OK);
    for (size_t i = 0; i < 4; i++) {
        fprintf(stderr, "# white noise: roughness %.3f\n", e[i].roughness);
        assert_close(e[i].roughness, 1.0, 0.12, 0);
        assert_int_equal(e[i].verdict, EMA_FRF_NOISE);
        /* the level against the strongest FRF of the reference */
        assert_true(e[i].level_db < -20);
    }
    for (size_t i = 4; i < nf; i++) {
        assert_int_equal(e[i].verdict, EMA_FRF_LIVE);
        assert_true(e[i].roughness < 0.05);
    }
    /* the configured limit is the one applied: above white noise's roughness of 1, the noise
     * passes; below the smooth FRFs' roughness, they do not */
    ema_screen_config c = ema_screen_config_default();
    c.max_roughness = 1.5;
    assert_int_equal(ema_screen_frfs(s, NULL, &c, e, NULL), EMA_OK);
    for (size_t i = 0; i < nf; i++)
        assert_int_equal(e[i].verdict, EMA_FRF_LIVE);
    c.max_roughness = 0.5 * fmin(e[4].roughness, e[5].roughness);
    assert_int_equal(ema_screen_frfs(s, NULL, &c, e, NULL), EMA_OK);
    for (size_t i = 0; i < nf; i++)
        assert_int_equal(e[i].verdict, EMA_FRF_NOISE);
    ema_frf_set_free(s);
}

/* Noise seen through an exponential window exp(-t/tau) on blocks of T = 1/df: the lines of its
 * spectrum are correlated, so it is smoother than white; the noise ratio of the window brings
 * the roughness back to 1. Spectra computed by a direct DFT of windowed white noise. */
static void exponential_window_noise(void **state)
{
    (void)state;
    const size_t N = 4096, nl = N / 2, nf = 3;
    const double fs = 4096.0, T = (double)N / fs;
    static const double ends[2] = {0.05, 0.01};
    uint64_t seed = 0x2545f4914f6cdd1dULL;
    double *x = malloc(N * sizeof *x);
    double complex *tw = malloc(N * sizeof *tw);
    assert_non_null(x);
    assert_non_null(tw);
    for (size_t j = 0; j < N; j++)
        tw[j] = cexp(-I * TWO_PI * (double)j / (double)N);
    for (int w = 0; w < 2; w++) {
        double tau = -T / log(ends[w]);
        ema_frf_set *s = make_set(nl, nf, 0);
        s->df_hz = 1.0 / T;
        s->exp_window_tau_s = tau;
        for (size_t i = 0; i < nf; i++) {
            for (size_t j = 0; j < N; j++)
                x[j] = ema_test_randn(&seed) * exp(-((double)j / fs) / tau);
            for (size_t k = 0; k < nl; k++) {
                double complex acc = 0;
                for (size_t j = 0; j < N; j++)
                    acc += x[j] * tw[(j * k) % N];
                s->h[k + i * nl] = acc;
            }
        }
        ema_screen_entry e[3];
        assert_int_equal(ema_screen_frfs(s, NULL, NULL, e, NULL), EMA_OK);
        for (size_t i = 0; i < nf; i++) {
            fprintf(stderr, "# window end %g: roughness %.3f\n", ends[w], e[i].roughness);
            assert_close(e[i].roughness, 1.0, 0.15, 0);
            assert_int_equal(e[i].verdict, EMA_FRF_NOISE);
        }
        /* without the window's correlation the same noise looks far smoother than noise */
        s->exp_window_tau_s = 0;
        assert_int_equal(ema_screen_frfs(s, NULL, NULL, e, NULL), EMA_OK);
        for (size_t i = 0; i < nf; i++)
            assert_true(e[i].roughness < (w == 0 ? 0.6 : 0.35));
        ema_frf_set_free(s);
    }
    free(x);
    free(tw);
}

static void coherence_rule(void **state)
{
    (void)state;
    ema_frf_set *s = make_set(801, 3, 1);
    for (size_t i = 0; i < 3; i++)
        for (size_t k = 0; k < s->n_freq; k++) {
            s->h[k + i * s->n_freq] = modal_frf(ema_frf_set_freq(s, k), 1.0 + (double)i);
            /* one average (coherence 1 everywhere), a poor FRF, a good one */
            s->coherence[k + i * s->n_freq] = i == 0 ? 1.0 : i == 1 ? 0.3 + 1e-4 * (double)(k % 7)
                                                                     : 0.93;
        }
    ema_screen_entry e[3];
    assert_int_equal(ema_screen_frfs(s, NULL, NULL, e, NULL), EMA_OK);
    assert_int_equal(e[0].verdict, EMA_FRF_LIVE);
    assert_true(isnan(e[0].median_coherence));
    assert_int_equal(e[1].verdict, EMA_FRF_NOISE);
    assert_close(e[1].median_coherence, 0.3003, 0, 1e-4);
    assert_int_equal(e[2].verdict, EMA_FRF_LIVE);
    assert_close(e[2].median_coherence, 0.93, 1e-12, 0);
    ema_screen_config c = ema_screen_config_default();
    c.min_coherence = 0.2;
    assert_int_equal(ema_screen_frfs(s, NULL, &c, e, NULL), EMA_OK);
    assert_int_equal(e[1].verdict, EMA_FRF_LIVE);
    ema_frf_set_free(s);
}

static void subset(void **state)
{
    (void)state;
    ema_frf_set *s = make_set(64, 4, 1), *t;
    ema_point pts[2] = {{1, "T01", "tread", 0.0, 1}, {3, "R", "rim", NAN, 1}};
    assert_int_equal(ema_frf_set_set_points(s, pts, 2, NULL), EMA_OK);
    s->exp_window_tau_s = 0.61;
    for (size_t i = 0; i < 4; i++)
        for (size_t k = 0; k < 64; k++) {
            s->h[k + i * 64] = (double)(i * 1000 + k) + I;
            s->coherence[k + i * 64] = 0.5 + 0.1 * (double)i;
        }
    unsigned char keep[4] = {1, 0, 1, 0}, none[4] = {0, 0, 0, 0};
    assert_int_equal(ema_frf_set_subset(s, keep, &t, NULL), EMA_OK);
    assert_int_equal(t->n_frf, 2);
    assert_int_equal(t->resp_node[1], 3);
    assert_close(creal(t->h[5 + 64]), 2005, 0, 0);
    assert_close(t->coherence[64], 0.7, 1e-15, 0);
    assert_close(t->exp_window_tau_s, 0.61, 0, 0);
    assert_close(t->df_hz, 0.25, 0, 0);
    assert_int_equal(t->n_points, 2);
    ema_frf_set_free(t);
    ema_error err;
    assert_int_equal(ema_frf_set_subset(s, none, &t, &err), EMA_EINVAL);
    assert_null(t);
    ema_frf_set_free(s);
}

/* Real accelerances of a roving-hammer test (tests/data/frf-roving3; 1 Hz lines, resonances a
 * few lines wide, no coherence): all live. */
static void real_roving_frfs_are_live(void **state)
{
    (void)state;
    ema_frf_set *s = make_set(1001, 3, 0);
    s->df_hz = 1;
    for (int i = 0; i < 3; i++) {
        char rel[64], path[512], line[256];
        snprintf(rel, sizeof rel, "frf-roving3/accelerance_ref%d_rsp1.csv", i + 1);
        FILE *fp = fopen(ema_test_data(path, sizeof path, rel), "r");
        assert_non_null(fp);
        assert_non_null(fgets(line, sizeof line, fp));
        for (size_t k = 0; k < 1001; k++) {
            double f, re, im;
            assert_int_equal(fscanf(fp, "%lf,%lf,%lf", &f, &re, &im), 3);
            s->h[k + (size_t)i * 1001] = re + I * im;
        }
        fclose(fp);
        s->resp_node[i] = 1;
        s->ref_node[i] = i + 1;
    }
    ema_screen_entry e[3];
    assert_int_equal(ema_screen_frfs(s, NULL, NULL, e, NULL), EMA_OK);
    for (int i = 0; i < 3; i++) {
        assert_int_equal(e[i].verdict, EMA_FRF_LIVE);
        assert_true(e[i].roughness < 0.01);
        assert_close(e[i].level_db, 0, 0, 1e-12); /* each the only FRF of its reference */
    }
    ema_frf_set_free(s);
}

/* The real impact recordings (tests/data/impact-siso) with a third channel: a real microphone's
 * record (tests/data/uff-fixtures/Sample_UFF58_ascii.uff), a signal the hammer did not cause.
 * Through ema frf the accelerometer's FRF is live, the microphone's at the noise floor by both
 * the coherence and the roughness. */
static void real_microphone_noise(void **state)
{
    (void)state;
    char path[512];
    ema_uff_file *mic;
    ema_error err;
    assert_int_equal(ema_uff_read(ema_test_data(path, sizeof path,
                                                "uff-fixtures/Sample_UFF58_ascii.uff"),
                                  &mic, &err),
                     EMA_OK);
    assert_true(mic->n_58 >= 1 && mic->d58[0].n >= 79000);
    const double *y = mic->d58[0].y;
    char camp[512];
    snprintf(camp, sizeof camp, "%s/mic.json", tmpdir);
    FILE *cf = fopen(camp, "w");
    assert_non_null(cf);
    fprintf(cf, "{\"format\": \"ema-campaign-1\", \"frf_type\": \"accelerance\",\n"
                " \"points\": [{\"node\": 1, \"direction\": \"+z\"}, {\"node\": 2}],\n"
                " \"channels\": [{\"channel\": 1, \"quantity\": \"force\", \"unit\": \"N\", "
                "\"scale\": 1.0},\n"
                "  {\"channel\": 2, \"quantity\": \"acceleration\", \"unit\": \"m/s^2\", "
                "\"node\": 1, \"scale\": 1.0},\n"
                "  {\"channel\": 3, \"quantity\": \"acceleration\", \"unit\": \"m/s^2\", "
                "\"node\": 2, \"scale\": 1.0}],\n"
                " \"recordings\": [");
    char wavs[5][600];
    for (int r = 0; r < 5; r++) {
        char rel[64], src[512];
        snprintf(rel, sizeof rel, "impact-siso/impact_%d.wav", r + 1);
        SF_INFO in = {0};
        SNDFILE *sf = sf_open(ema_test_data(src, sizeof src, rel), SFM_READ, &in);
        assert_non_null(sf);
        assert_int_equal(in.channels, 2);
        size_t n = (size_t)in.frames;
        float *a = malloc(2 * n * sizeof *a), *b = malloc(3 * n * sizeof *b);
        assert_non_null(a);
        assert_non_null(b);
        assert_int_equal(sf_readf_float(sf, a, in.frames), in.frames);
        sf_close(sf);
        /* a different stretch of the microphone for each recording, its mean removed and its
         * level that of the accelerometer's tail */
        size_t off = (size_t)r * 10000;
        assert_true(off + n <= mic->d58[0].n);
        double mean = 0;
        for (size_t j = 0; j < n; j++)
            mean += y[off + j];
        mean /= (double)n;
        for (size_t j = 0; j < n; j++) {
            b[3 * j] = a[2 * j];
            b[3 * j + 1] = a[2 * j + 1];
            b[3 * j + 2] = (float)(200.0 * (y[off + j] - mean));
        }
        snprintf(wavs[r], sizeof wavs[r], "%s/mic%d.wav", tmpdir, r);
        SF_INFO out = {0};
        out.samplerate = in.samplerate;
        out.channels = 3;
        out.format = SF_FORMAT_WAV | SF_FORMAT_FLOAT;
        SNDFILE *wf = sf_open(wavs[r], SFM_WRITE, &out);
        assert_non_null(wf);
        assert_int_equal(sf_writef_float(wf, b, in.frames), in.frames);
        sf_close(wf);
        free(a), free(b);
        fprintf(cf, "%s{\"file\": \"%s\", \"excitation_node\": 1}", r ? ", " : "", wavs[r]);
    }
    /* the microphone never decays: the decay check (at most 100 % here) would reject every hit */
    fprintf(cf, "],\n \"processing\": {\"band_hz\": [100, 5000], \"decay_limit\": 1}}\n");
    fclose(cf);
    ema_uff_file_free(mic);
    ema_campaign *c;
    assert_int_equal(ema_campaign_read(camp, &c, &err), EMA_OK);
    ema_frf_set *s;
    ema_frf_report *rep;
    if (ema_frf_run(c, NULL, &s, &rep, &err) != EMA_OK) {
        print_error("ema_frf_run: %s\n", err.detail);
        fail();
    }
    assert_int_equal(s->n_frf, 2);
    assert_non_null(s->coherence);
    ema_screen_entry e[2];
    assert_int_equal(ema_screen_frfs(s, NULL, NULL, e, &err), EMA_OK);
    int acc = s->resp_node[0] == 1 ? 0 : 1;
    for (int i = 0; i < 2; i++)
        fprintf(stderr, "# response %d: roughness %.4f, median coherence %.3f, %.1f dB\n",
                s->resp_node[i], e[i].roughness, e[i].median_coherence, e[i].level_db);
    assert_int_equal(e[acc].verdict, EMA_FRF_LIVE);
    assert_true(e[acc].median_coherence > 0.9);
    assert_true(e[acc].roughness < 0.05);
    assert_int_equal(e[1 - acc].verdict, EMA_FRF_NOISE);
    assert_true(e[1 - acc].median_coherence < 0.5);
    assert_true(e[1 - acc].roughness > 0.5);
    ema_frf_report_free(rep);
    ema_frf_set_free(s);
    ema_campaign_free(c);
    for (int r = 0; r < 5; r++)
        unlink(wavs[r]);
    unlink(camp);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(zero_constant_and_live),
        cmocka_unit_test(white_noise_has_roughness_one),
        cmocka_unit_test(exponential_window_noise),
        cmocka_unit_test(coherence_rule),
        cmocka_unit_test(subset),
        cmocka_unit_test(real_roving_frfs_are_live),
        cmocka_unit_test(real_microphone_noise),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
