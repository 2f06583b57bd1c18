/* Virtual hammer test: exact modal time responses against independent references (Duhamel
 * integral by quadrature, the modal accelerance), the FLAC round trip, no wrap-around, the
 * fault options and determinism. */
#include <complex.h>
#include <string.h>
#include <unistd.h>
#include <sndfile.h>
#include <jansson.h>
#include "ema_test.h"
#include "ema.h"

#define TWO_PI 6.283185307179586

/* A 3-mode model over nodes 1, 2, 3 plus a fixed node 9 (zero shape). */
static ema_simulate_model *small_model(void)
{
    ema_simulate_model *m;
    assert_int_equal(ema_simulate_model_alloc(&m, 3, 4, NULL), EMA_OK);
    const double f[3] = {45.3, 131.7, 213.9}, z[3] = {0.021, 0.027, 0.033};
    const double phi[4][3] = {{0.41, 0.37, -0.29}, {0.23, -0.44, 0.31}, {0.52, 0.18, 0.47},
                              {0, 0, 0}};
    const int node[4] = {1, 2, 3, 9};
    for (int r = 0; r < 3; r++) {
        m->frequency_hz[r] = f[r];
        m->damping_ratio[r] = z[r];
        for (int j = 0; j < 4; j++)
            m->shape[j + r * 4] = phi[j][r];
    }
    for (int j = 0; j < 4; j++)
        m->dof_node[j] = node[j];
    return m;
}

static ema_point pts[4];
static const int resp_nodes[3] = {1, 3, 9};
static const int exc_nodes[3] = {1, 2, 3};

static ema_simulate_layout small_layout(size_t n_rec)
{
    const char *labels[4] = {"P1", "P2", "P3", "R"};
    const int node[4] = {1, 2, 3, 9};
    for (int i = 0; i < 4; i++) {
        memset(&pts[i], 0, sizeof pts[i]);
        pts[i].node = node[i];
        snprintf(pts[i].label, sizeof pts[i].label, "%s", labels[i]);
        snprintf(pts[i].part, sizeof pts[i].part, "%s", i == 3 ? "rim" : "tread");
        pts[i].angle_deg = 30.0 * i;
        pts[i].direction = EMA_DIR_RADIAL;
    }
    ema_simulate_layout l = {4, pts, 3, resp_nodes, n_rec, exc_nodes};
    return l;
}

/* Reference: a(t) = phi_j phi_i (f(t) - 2 zeta w q'(t) - w^2 q(t)) for one mode, q and q' from
 * the Duhamel integral of the pulse with h and h', by 8-point Gauss-Legendre on 200 panels. */
static double duhamel_accel(double fr, double zeta, double pp, const ema_simulate_pulse *p,
                            double t)
{
    static const double gx[8] = {-0.9602898564975363, -0.7966664774136267, -0.5255324099163290,
                                 -0.1834346424956498, 0.1834346424956498, 0.5255324099163290,
                                 0.7966664774136267, 0.9602898564975363};
    static const double gw[8] = {0.1012285362903763, 0.2223810344533745, 0.3137066458778873,
                                 0.3626837833783620, 0.3626837833783620, 0.3137066458778873,
                                 0.2223810344533745, 0.1012285362903763};
    double w = TWO_PI * fr, wd = w * sqrt(1 - zeta * zeta), s = zeta * w;
    double a = p->start_s, b = fmin(t, p->start_s + p->duration_s);
    double q = 0, qd = 0, ft = 0;
    if (t >= p->start_s && t <= p->start_s + p->duration_s) {
        double v = sin(M_PI * (t - p->start_s) / p->duration_s);
        ft = p->peak_n * (p->shape == EMA_SIMULATE_HANN ? v * v : v);
    }
    if (b > a) {
        int panels = 200;
        double hpan = (b - a) / panels;
        for (int k = 0; k < panels; k++)
            for (int g = 0; g < 8; g++) {
                double tau = a + hpan * (k + 0.5 + 0.5 * gx[g]);
                double v = sin(M_PI * (tau - p->start_s) / p->duration_s);
                double f = p->peak_n * (p->shape == EMA_SIMULATE_HANN ? v * v : v);
                double u = t - tau, e = exp(-s * u);
                q += 0.5 * hpan * gw[g] * f * e * sin(wd * u) / wd;
                qd += 0.5 * hpan * gw[g] * f * e * (cos(wd * u) - s / wd * sin(wd * u));
            }
    }
    return pp * (ft - 2 * zeta * w * qd - w * w * q);
}

static void single_mode_matches_duhamel_integral(void **state)
{
    (void)state;
    ema_simulate_model *m;
    assert_int_equal(ema_simulate_model_alloc(&m, 1, 2, NULL), EMA_OK);
    m->frequency_hz[0] = 37.3;
    m->damping_ratio[0] = 0.021;
    m->shape[0] = 0.37;
    m->shape[1] = -0.53;
    m->dof_node[0] = 1;
    m->dof_node[1] = 2;
    for (int shape = 0; shape < 2; shape++) {
        ema_simulate_pulse p = {shape ? EMA_SIMULATE_HANN : EMA_SIMULATE_HALF_SINE, 0.01234,
                                2.3e-3, 517.0};
        double fs = 5000;
        size_t n = 1500, resp[2] = {0, 1};
        double *out = malloc(2 * n * sizeof *out);
        assert_int_equal(ema_simulate_accel(m, 0, resp, 2, &p, 1, fs, n, out, NULL), EMA_OK);
        double peak = 0;
        for (size_t k = 0; k < n; k++)
            peak = fmax(peak, fabs(out[k]));
        assert_true(peak > 1);
        for (size_t k = 0; k < n; k += 7) {
            double t = (double)k / fs;
            assert_close(out[k], duhamel_accel(37.3, 0.021, 0.37 * 0.37, &p, t), 0, 1e-9 * peak);
            assert_close(out[k + n], duhamel_accel(37.3, 0.021, -0.53 * 0.37, &p, t), 0,
                         1e-9 * peak);
        }
        free(out);
    }
    ema_simulate_model_free(m);
}

/* Fourier transform of a sampled signal at f (X = sum x e^{-i w t}). */
static double complex dft(const double *x, size_t n, double fs, double f)
{
    double complex s = 0;
    for (size_t k = 0; k < n; k++)
        s += x[k] * cexp(-I * TWO_PI * f * (double)k / fs);
    return s;
}

static double complex accelerance(const ema_simulate_model *m, size_t j, size_t i, double f)
{
    double w = TWO_PI * f;
    double complex h = 0;
    for (size_t r = 0; r < m->n_modes; r++) {
        double wr = TWO_PI * m->frequency_hz[r];
        h += m->shape[j + r * m->n_dof] * m->shape[i + r * m->n_dof] * (-w * w) /
             (wr * wr - w * w + 2 * I * m->damping_ratio[r] * wr * w);
    }
    return h;
}

static void spectrum_ratio_matches_modal_accelerance(void **state)
{
    (void)state;
    ema_simulate_model *m = small_model();
    ema_simulate_layout l = small_layout(2);
    /* half-sine at 4x and 16x oversampling, Hann at 4x */
    for (int run = 0; run < 3; run++) {
        int shape = run == 2;
        ema_simulate_config cfg;
        ema_simulate_config_default(&cfg);
        cfg.snr_db = INFINITY;
        cfg.hits = 1;
        cfg.hit_period_s = 4.0;
        cfg.shape = shape ? EMA_SIMULATE_HANN : EMA_SIMULATE_HALF_SINE;
        cfg.oversample = run == 1 ? 16 : 0;
        ema_simulate_campaign *c;
        assert_int_equal(ema_simulate_run(m, &l, &cfg, &c, NULL), EMA_OK);
        assert_int_equal(c->oversample, run == 1 ? 16 : 4);
        const double lines[] = {20.5, 45.0, 77.25, 131.5, 180.0, 213.75, 300.0};
        double worst = 0;
        for (size_t r = 0; r < 2; r++) {
            const double *d = c->data + c->n_samples * c->n_chan * r;
            for (size_t li = 0; li < sizeof lines / sizeof lines[0]; li++) {
                double complex F = dft(d, c->n_samples, c->fs_hz, lines[li]);
                for (size_t ch = 1; ch <= 2; ch++) {
                    double complex A = dft(d + ch * c->n_samples, c->n_samples, c->fs_hz,
                                           lines[li]);
                    size_t jd = ch == 1 ? 0 : 2;
                    double complex want = accelerance(m, jd, r, lines[li]);
                    double e = cabs(A / F - want) / cabs(want);
                    worst = fmax(worst, e);
                    if (getenv("SIM_DEBUG"))
                        print_message("# r%zu ch%zu f %g e %.2e\n", r, ch, lines[li], e);
                }
            }
            /* the fixed node records exactly nothing */
            for (size_t k = 0; k < c->n_samples; k++)
                assert_true(d[k + 3 * c->n_samples] == 0);
        }
        print_message("# %s pulse, oversampling %d: largest relative error of "
                      "FFT(acc)/FFT(force) %.2e\n", shape ? "hann" : "half-sine", c->oversample,
                      worst);
        assert_true(worst < 5e-5);
        ema_simulate_campaign_free(c);
    }
    ema_simulate_model_free(m);
}

static void no_wrap_around_and_noise_level(void **state)
{
    (void)state;
    ema_simulate_model *m = small_model();
    ema_simulate_layout l = small_layout(3);
    ema_simulate_config cfg;
    ema_simulate_config_default(&cfg);
    for (int noisy = 0; noisy < 2; noisy++) {
        cfg.snr_db = noisy ? 40 : INFINITY;
        ema_simulate_campaign *c;
        assert_int_equal(ema_simulate_run(m, &l, &cfg, &c, NULL), EMA_OK);
        for (size_t r = 0; r < 3; r++) {
            const ema_simulate_pulse *p = &c->pulses[c->pulse_first[r]];
            assert_int_equal(c->pulse_first[r + 1] - c->pulse_first[r], 3);
            size_t quiet = (size_t)((p[0].start_s - 0.015) * c->fs_hz);
            for (size_t ch = 0; ch < c->n_chan; ch++) {
                const double *d = c->data + c->n_samples * (ch + c->n_chan * r);
                double ss = 0;
                for (size_t k = 0; k < quiet; k++)
                    ss += d[k] * d[k];
                double rms = sqrt(ss / (double)quiet);
                if (!noisy) {
                    assert_true(rms == 0);
                    /* the last hit has not fully decayed at the end: a circular method would
                     * have put that tail before the first hit */
                    if (ch == 1)
                        assert_true(fabs(d[c->n_samples - 1]) > 0);
                } else {
                    assert_close(rms, c->noise_rms[ch + c->n_chan * r], 0.25, 0);
                }
            }
        }
        ema_simulate_campaign_free(c);
    }
    ema_simulate_model_free(m);
}

static size_t read_flac(const char *path, double **out, int *chans, int *fs)
{
    SF_INFO info;
    memset(&info, 0, sizeof info);
    SNDFILE *sf = sf_open(path, SFM_READ, &info);
    assert_non_null(sf);
    assert_int_equal(info.format, SF_FORMAT_FLAC | SF_FORMAT_PCM_24);
    double *buf = malloc((size_t)info.frames * (size_t)info.channels * sizeof *buf);
    assert_int_equal(sf_readf_double(sf, buf, info.frames), info.frames);
    sf_close(sf);
    *out = buf;
    *chans = info.channels;
    *fs = info.samplerate;
    return (size_t)info.frames;
}

static void path_in(char *buf, size_t cap, const char *dir, const char *rel)
{
    snprintf(buf, cap, "%s/%s", dir, rel);
}

static void flac_round_trip_and_campaign_file(void **state)
{
    (void)state;
    ema_simulate_model *m = small_model();
    ema_simulate_layout l = small_layout(3);
    ema_simulate_config cfg;
    ema_simulate_config_default(&cfg);
    cfg.hits = 2;
    ema_simulate_campaign *c;
    assert_int_equal(ema_simulate_run(m, &l, &cfg, &c, NULL), EMA_OK);
    snprintf(c->name, sizeof c->name, "three-point test");
    ema_mode_set *truth;
    assert_int_equal(ema_mode_set_alloc(&truth, 3, 4, NULL), EMA_OK);
    snprintf(truth->method, sizeof truth->method, "simulation");
    snprintf(truth->scaling, sizeof truth->scaling, "mass-normalised");
    for (size_t r = 0; r < 3; r++) {
        truth->modes[r].frequency_hz = m->frequency_hz[r];
        truth->modes[r].damping_ratio = m->damping_ratio[r];
        for (size_t j = 0; j < 4; j++)
            truth->modes[r].shape[j] = m->shape[j + r * 4];
    }
    for (size_t j = 0; j < 4; j++) {
        truth->dof_node[j] = m->dof_node[j];
        truth->dof_dir[j] = EMA_DIR_RADIAL;
    }
    char dir[256], sub[300], path[400];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(sub, sizeof sub, "%s/camp", dir);
    ema_error err;
    assert_int_equal(ema_simulate_write(c, sub, truth, NULL, NULL, &err), EMA_OK);
    const char *files[3] = {"hits/P1.flac", "hits/P2.flac", "hits/P3.flac"};
    double worst = 0;
    for (size_t r = 0; r < 3; r++) {
        path_in(path, sizeof path, sub, files[r]);
        double *buf;
        int ch, fs;
        size_t n = read_flac(path, &buf, &ch, &fs);
        assert_int_equal(n, c->n_samples);
        assert_int_equal(ch, 4);
        assert_int_equal(fs, 2560);
        for (size_t k = 0; k < n; k++)
            for (int q = 0; q < 4; q++) {
                double want = c->data[k + c->n_samples * ((size_t)q + 4 * r)];
                double e = fabs(buf[k * 4 + (size_t)q] * c->scale[q] - want) / c->scale[q];
                worst = fmax(worst, e);
            }
        free(buf);
    }
    print_message("# largest FLAC round-trip error: %.3g of full scale (2^-23 = %.3g)\n", worst,
                  ldexp(1, -23));
    assert_true(worst <= ldexp(1, -24) * (1 + 1e-9));
    /* headroom: every channel peak between 1/(2 x 2.5) and 1/2 of its full scale */
    for (size_t q = 0; q < 3; q++) {
        double peak = 0;
        for (size_t k = 0; k < c->n_samples * 3; k++) {
            size_t r = k / c->n_samples, kk = k % c->n_samples;
            peak = fmax(peak, fabs(c->data[kk + c->n_samples * (q + 4 * r)]));
        }
        assert_true(peak <= c->scale[q] / 2 && peak >= c->scale[q] / 5.0);
    }
    /* the campaign file */
    path_in(path, sizeof path, sub, "campaign.json");
    json_error_t je;
    json_t *root = json_load_file(path, 0, &je);
    assert_non_null(root);
    assert_string_equal(json_string_value(json_object_get(root, "format")), "ema-campaign-1");
    assert_string_equal(json_string_value(json_object_get(root, "name")), "three-point test");
    assert_string_equal(json_string_value(json_object_get(root, "frf_type")), "accelerance");
    json_t *chs = json_object_get(root, "channels");
    assert_int_equal(json_array_size(chs), 4);
    for (size_t q = 0; q < 4; q++) {
        json_t *o = json_array_get(chs, q);
        assert_int_equal(json_integer_value(json_object_get(o, "channel")), (json_int_t)q + 1);
        assert_close(json_number_value(json_object_get(o, "scale")), c->scale[q], 1e-14, 0);
        if (q > 0)
            assert_int_equal(json_integer_value(json_object_get(o, "node")), resp_nodes[q - 1]);
    }
    json_t *recs = json_object_get(root, "recordings");
    assert_int_equal(json_array_size(recs), 3);
    assert_string_equal(json_string_value(json_object_get(json_array_get(recs, 1), "file")),
                        files[1]);
    assert_int_equal(json_integer_value(json_object_get(json_array_get(recs, 2),
                                                        "excitation_node")), 3);
    json_t *pr = json_object_get(root, "processing");
    assert_close(json_number_value(json_array_get(json_object_get(pr, "band_hz"), 1)), 320, 0, 0);
    assert_string_equal(json_string_value(json_object_get(pr, "estimator")), "H1");
    json_decref(root);
    /* the truth */
    path_in(path, sizeof path, sub, "truth.json");
    ema_mode_set *back;
    assert_int_equal(ema_modes_read(path, &back, NULL), EMA_OK);
    assert_int_equal(back->n_modes, 3);
    assert_close(back->modes[1].frequency_hz, 131.7, 1e-14, 0);
    ema_mode_set_free(back);
    /* nothing else left behind */
    char stage[400];
    snprintf(stage, sizeof stage, "%s/.tmp-simulate.%ld", sub, (long)getpid());
    assert_null(fopen(stage, "r"));
    for (size_t r = 0; r < 3; r++) {
        path_in(path, sizeof path, sub, files[r]);
        remove(path);
    }
    path_in(path, sizeof path, sub, "campaign.json");
    remove(path);
    path_in(path, sizeof path, sub, "truth.json");
    remove(path);
    path_in(path, sizeof path, sub, "hits");
    assert_int_equal(remove(path), 0);
    assert_int_equal(remove(sub), 0);
    assert_int_equal(remove(dir), 0);
    ema_mode_set_free(truth);
    ema_simulate_campaign_free(c);
    ema_simulate_model_free(m);
}

static void double_hit_and_overload_do_what_they_say(void **state)
{
    (void)state;
    ema_simulate_model *m = small_model();
    ema_simulate_layout l = small_layout(3);
    ema_simulate_config cfg;
    ema_simulate_config_default(&cfg);
    cfg.double_hit_in = 2;
    cfg.overload_in = 3;
    ema_simulate_campaign *c;
    assert_int_equal(ema_simulate_run(m, &l, &cfg, &c, NULL), EMA_OK);
    /* recording 2: four pulses, the rebound 5-20 ms after the second hit, 30-60 % of it */
    assert_int_equal(c->pulse_first[2] - c->pulse_first[1], 4);
    const ema_simulate_pulse *p = &c->pulses[c->pulse_first[1]];
    double gap = p[2].start_s - p[1].start_s;
    assert_true(gap >= 5e-3 && gap <= 20e-3);
    assert_true(p[2].peak_n >= 0.3 * p[1].peak_n && p[2].peak_n <= 0.6 * p[1].peak_n);
    /* ... and the recorded force shows two separate contacts in the second hit */
    const double *f = c->data + c->n_samples * c->n_chan * 1;
    size_t k0 = (size_t)(p[1].start_s * c->fs_hz) - 5, k1 = k0 + (size_t)(0.03 * c->fs_hz);
    double peak = 0;
    for (size_t k = k0; k < k1; k++)
        peak = fmax(peak, f[k]);
    int runs = 0, above = 0;
    for (size_t k = k0; k < k1; k++) {
        int a = f[k] > 0.15 * peak;
        runs += a && !above;
        above = a;
    }
    assert_int_equal(runs, 2);
    /* the other recordings have single contacts */
    assert_int_equal(c->pulse_first[1] - c->pulse_first[0], 3);
    /* recording 3: written, its second hit clips, nothing else does */
    char dir[256], path[400];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    assert_int_equal(ema_simulate_write(c, dir, NULL, NULL, NULL, NULL), EMA_OK);
    const char *files[3] = {"hits/P1.flac", "hits/P2.flac", "hits/P3.flac"};
    for (size_t r = 0; r < 3; r++) {
        path_in(path, sizeof path, dir, files[r]);
        double *buf;
        int ch, fs;
        size_t n = read_flac(path, &buf, &ch, &fs);
        size_t clipped[3] = {0, 0, 0};
        for (size_t k = 0; k < n; k++)
            for (int q = 0; q < ch; q++)
                if (fabs(buf[k * (size_t)ch + (size_t)q]) >= 1 - ldexp(1, -22))
                    clipped[(size_t)((double)k / c->fs_hz / cfg.hit_period_s)]++;
        free(buf);
        assert_int_equal(clipped[0], 0);
        assert_int_equal(clipped[2], 0);
        if (r == 2)
            assert_true(clipped[1] > 0);
        else
            assert_int_equal(clipped[1], 0);
        remove(path);
    }
    /* the unclipped peak of the overloaded hit is 1.5 x full scale on its worst channel */
    double worst = 0;
    const double *d = c->data + c->n_samples * c->n_chan * 2;
    for (size_t q = 0; q < c->n_chan; q++)
        for (size_t k = c->n_samples / 3; k < 2 * c->n_samples / 3; k++)
            worst = fmax(worst, fabs(d[k + q * c->n_samples]) / c->scale[q]);
    assert_close(worst, 1.5, 0.02, 0);
    path_in(path, sizeof path, dir, "campaign.json");
    remove(path);
    path_in(path, sizeof path, dir, "hits");
    assert_int_equal(remove(path), 0);
    assert_int_equal(remove(dir), 0);
    ema_simulate_campaign_free(c);
    ema_simulate_model_free(m);
}

/* FNV-1a of a whole file. */
static uint64_t file_hash(const char *path, size_t *len)
{
    FILE *fp = fopen(path, "rb");
    assert_non_null(fp);
    uint64_t h = 1469598103934665603ULL;
    int ch;
    *len = 0;
    while ((ch = fgetc(fp)) != EOF) {
        h = (h ^ (uint64_t)ch) * 1099511628211ULL;
        (*len)++;
    }
    fclose(fp);
    return h;
}

static void same_seed_same_files_other_seed_other_noise(void **state)
{
    (void)state;
    ema_simulate_model *m = small_model();
    ema_simulate_layout l = small_layout(2);
    ema_simulate_config cfg;
    ema_simulate_config_default(&cfg);
    cfg.hits = 2;
    char dir[3][256];
    uint64_t hash[3][3];
    ema_simulate_campaign *c[3];
    const uint64_t seeds[3] = {7, 7, 8};
    const char *files[3] = {"campaign.json", "hits/P1.flac", "hits/P2.flac"};
    for (int i = 0; i < 3; i++) {
        cfg.seed = seeds[i];
        assert_int_equal(ema_simulate_run(m, &l, &cfg, &c[i], NULL), EMA_OK);
        assert_non_null(ema_test_tmpdir(dir[i], sizeof dir[i]));
        assert_int_equal(ema_simulate_write(c[i], dir[i], NULL, NULL, NULL, NULL), EMA_OK);
        for (int f = 0; f < 3; f++) {
            char path[400];
            size_t len;
            path_in(path, sizeof path, dir[i], files[f]);
            hash[i][f] = file_hash(path, &len);
            assert_true(len > 0);
        }
    }
    for (int f = 0; f < 3; f++)
        assert_true(hash[0][f] == hash[1][f]);
    assert_true(hash[0][1] != hash[2][1]);
    assert_true(hash[0][2] != hash[2][2]);
    assert_memory_equal(c[0]->data, c[1]->data, c[0]->n_samples * 8 * sizeof(double));
    /* a different seed: different noise samples on every channel (and different hits) */
    size_t differ = 0, n = c[0]->n_samples * c[0]->n_chan * 2;
    for (size_t k = 0; k < n; k++)
        differ += c[0]->data[k] != c[2]->data[k];
    assert_true(differ > n * 9 / 10);
    for (int i = 0; i < 3; i++) {
        for (int f = 0; f < 3; f++) {
            char path[400];
            path_in(path, sizeof path, dir[i], files[f]);
            remove(path);
        }
        char path[400];
        path_in(path, sizeof path, dir[i], "hits");
        remove(path);
        remove(dir[i]);
        ema_simulate_campaign_free(c[i]);
    }
    ema_simulate_model_free(m);
}

static int cancel_now(void *user)
{
    int *calls = user;
    return ++*calls >= 2;
}

static void bad_input_and_cancelled_write_leave_nothing(void **state)
{
    (void)state;
    ema_simulate_model *m = small_model();
    ema_simulate_layout l = small_layout(3);
    ema_simulate_config cfg;
    ema_simulate_campaign *c;
    ema_error err;
    ema_simulate_config_default(&cfg);
    cfg.fs_hz = 0;
    assert_int_equal(ema_simulate_run(m, &l, &cfg, &c, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "fs_hz"));
    ema_simulate_config_default(&cfg);
    cfg.overload_in = 4;
    assert_int_equal(ema_simulate_run(m, &l, &cfg, &c, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "overload_in"));
    ema_simulate_config_default(&cfg);
    const int bad_exc[1] = {5};
    ema_simulate_layout lb = l;
    lb.exc_node = bad_exc;
    lb.n_rec = 1;
    assert_int_equal(ema_simulate_run(m, &lb, &cfg, &c, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "node 5"));
    /* a mode set that is not mass-normalised is refused */
    ema_mode_set *set;
    assert_int_equal(ema_mode_set_alloc(&set, 1, 1, NULL), EMA_OK);
    set->modes[0].frequency_hz = 10;
    set->dof_node[0] = 1;
    ema_simulate_model *mm;
    const int nd[1] = {1};
    assert_int_equal(ema_simulate_model_from_modes(set, 1, nd, nd, &mm, &err), EMA_EINVAL);
    snprintf(set->scaling, sizeof set->scaling, "mass-normalised");
    set->modes[0].shape[0] = 0.5;
    assert_int_equal(ema_simulate_model_from_modes(set, 1, nd, nd, &mm, &err), EMA_OK);
    assert_close(mm->shape[0], 0.5, 0, 0);
    ema_simulate_model_free(mm);
    ema_mode_set_free(set);
    /* cancelled after the first recording: the new folder is gone again */
    assert_int_equal(ema_simulate_run(m, &l, &cfg, &c, NULL), EMA_OK);
    char dir[256], sub[300];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(sub, sizeof sub, "%s/new", dir);
    int calls = 0;
    assert_int_equal(ema_simulate_write(c, sub, NULL, cancel_now, &calls, &err), EMA_EIO);
    assert_non_null(strstr(err.detail, "interrupted"));
    assert_int_equal(remove(dir), 0); /* empty: nothing was left */
    ema_simulate_campaign_free(c);
    ema_simulate_model_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(single_mode_matches_duhamel_integral),
        cmocka_unit_test(spectrum_ratio_matches_modal_accelerance),
        cmocka_unit_test(no_wrap_around_and_noise_level),
        cmocka_unit_test(flac_round_trip_and_campaign_file),
        cmocka_unit_test(double_hit_and_overload_do_what_they_say),
        cmocka_unit_test(same_seed_same_files_other_seed_other_noise),
        cmocka_unit_test(bad_input_and_cancelled_write_leave_nothing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
