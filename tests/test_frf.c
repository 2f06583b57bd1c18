/* FRF estimation against closed-form responses of 1- and 2-DOF systems. */
#include <complex.h>
#include <string.h>

#include "ema_test.h"
#include "ema/frf.h"
#include "ema/window.h"

/* Exact displacement and velocity of a unit-mass mode (omega_n, zeta) driven by the smooth pulse
 * f(t) = F0 sin^4(pi t / T) on [0, T] (a real analyser's anti-alias filter is not needed: the
 * pulse's spectrum falls as 1/f^5). Closed form by complex exponentials:
 * sin^4(u) = (3 - 4 cos 2u + cos 4u) / 8, x = int h(t - s) f(s) ds, h(t) = Im(e^{lambda t}) / w_d. */
static double complex seg(double complex lam, double complex mu, double t, double T)
{
    /* int_0^{min(t,T)} e^{lam (t - s)} e^{mu s} ds */
    double tau = t < T ? t : T;
    if (cabs(mu - lam) < 1e-300)
        return cexp(lam * t) * tau;
    return cexp(lam * t) * (cexp((mu - lam) * tau) - 1.0) / (mu - lam);
}

static void mode_response(double wn, double zeta, double F0, double T, double t, double *x,
                          double *v)
{
    if (t <= 0) {
        *x = *v = 0;
        return;
    }
    double wd = wn * sqrt(1 - zeta * zeta);
    double complex lam = -zeta * wn + I * wd, lamc = conj(lam);
    double W = M_PI / T;
    const double complex mu[5] = {0, 2 * I * W, -2 * I * W, 4 * I * W, -4 * I * W};
    const double c[5] = {3.0 / 8, -1.0 / 4, -1.0 / 4, 1.0 / 16, 1.0 / 16};
    double complex xs = 0, vs = 0;
    for (int q = 0; q < 5; q++) {
        double complex a = seg(lam, mu[q], t, T), b = seg(lamc, mu[q], t, T);
        xs += c[q] * (a - b);
        vs += c[q] * (lam * a - lamc * b);
    }
    *x = creal(F0 * xs / (2.0 * I * wd));
    *v = creal(F0 * vs / (2.0 * I * wd));
}

static double pulse(double F0, double T, double t)
{
    if (t < 0 || t > T)
        return 0.0;
    double s = sin(M_PI * t / T);
    return F0 * s * s * s * s;
}

/* Accelerance of a 2-DOF proportional system from its modes: sum_r phi_jr phi_ir (-w^2) /
 * (w_r^2 - w^2 + 2 i zeta_r w_r w); unit modal masses. */
typedef struct {
    int n_modes;
    double wn[2], zeta[2];
    double phi[2][2]; /* phi[dof][mode] */
    double mass;      /* SDOF: physical mass (phi = 1/sqrt(m)) */
} modal_model;

static double complex accelerance(const modal_model *m, int j, int i, double w)
{
    double complex h = 0;
    for (int r = 0; r < m->n_modes; r++)
        h += m->phi[j][r] * m->phi[i][r] * (-w * w) /
             (m->wn[r] * m->wn[r] - w * w + 2.0 * I * m->zeta[r] * m->wn[r] * w);
    return h;
}

/* Acceleration at dof j for a force at dof i: a = sum_r phi_jr phi_ir (f - 2 z w v - w^2 x). */
static void simulate(const modal_model *m, int j, int i, double F0, double T, double t0,
                     double fs, size_t n, double *force, double *acc)
{
    for (size_t k = 0; k < n; k++) {
        double t = (double)k / fs - t0;
        double f = pulse(F0, T, t);
        force[k] = f;
        double a = 0;
        for (int r = 0; r < m->n_modes; r++) {
            double x, v;
            mode_response(m->wn[r], m->zeta[r], F0, T, t, &x, &v);
            a += m->phi[j][r] * m->phi[i][r] *
                 (f - 2.0 * m->zeta[r] * m->wn[r] * v - m->wn[r] * m->wn[r] * x);
        }
        acc[k] = a;
    }
}

static modal_model sdof(double fn, double zeta, double mass)
{
    modal_model m;
    memset(&m, 0, sizeof m);
    m.n_modes = 1;
    m.wn[0] = 2 * M_PI * fn;
    m.zeta[0] = zeta;
    m.phi[0][0] = 1.0 / sqrt(mass);
    return m;
}

static double deg(double complex z)
{
    return carg(z) * 180.0 / M_PI;
}

/* Check H1 against the model around each resonance (+- 3 half-power bandwidths). */
static void check_around(const modal_model *m, int j, int i, const double complex *h, size_t k0,
                         size_t nl, double df, double mag_tol, double phase_tol_deg)
{
    for (int r = 0; r < m->n_modes; r++) {
        double fn = m->wn[r] / (2 * M_PI), bw = 2 * m->zeta[r] * fn;
        int checked = 0;
        for (size_t k = 0; k < nl; k++) {
            double f = (double)(k0 + k) * df;
            if (fabs(f - fn) > 3 * bw)
                continue;
            double complex want = accelerance(m, j, i, 2 * M_PI * f);
            assert_close(cabs(h[k]), cabs(want), mag_tol, 0);
            double dphi = deg(h[k] / want);
            assert_close(dphi, 0.0, 0, phase_tol_deg);
            checked++;
        }
        assert_true(checked >= 5);
    }
}

static void sdof_h1_matches_closed_form(void **state)
{
    (void)state;
    double fs = 8192, fn = 80, zeta = 0.02, mass = 2.0;
    size_t n = 4 * 8192;
    modal_model m = sdof(fn, zeta, mass);
    double *f = malloc(n * sizeof *f), *a = malloc(n * sizeof *a);
    simulate(&m, 0, 0, 150.0, 0.003, 0.01, fs, n, f, a);
    ema_frf_config cfg;
    ema_frf_config_default(&cfg, fs, n, 1);
    cfg.band_hi_hz = 400;
    ema_frf_estimator *est;
    assert_int_equal(ema_frf_estimator_create(&est, &cfg, NULL), EMA_OK);
    const double *resp[1] = {a};
    ema_hit hit;
    memset(&hit, 0, sizeof hit);
    assert_int_equal(ema_frf_estimator_push(est, f, resp, &hit, NULL), EMA_OK);
    assert_int_equal(hit.verdict, EMA_HIT_OK);
    size_t k0, nl;
    ema_frf_estimator_lines(est, &k0, &nl);
    assert_int_equal(k0, 0);
    double complex *h = malloc(nl * sizeof *h);
    double *coh = malloc(nl * sizeof *coh);
    assert_int_equal(ema_frf_estimator_result(est, EMA_H1, h, coh, nl, NULL), EMA_OK);
    check_around(&m, 0, 0, h, k0, nl, fs / (double)n, 0.005, 0.5);
    /* sign convention: accelerance at resonance is i w / c: phase +90 degrees */
    size_t kr = (size_t)llround(fn / (fs / (double)n));
    assert_close(deg(h[kr]), 90.0, 0, 1.0);
    /* and the peak level is 1 / (2 zeta m) */
    assert_close(cabs(h[kr]), 1.0 / (2 * zeta * mass), 0.005, 0);
    free(h);
    free(coh);
    free(f);
    free(a);
    ema_frf_estimator_destroy(est);
}

static void two_dof_h1_matches_closed_form(void **state)
{
    (void)state;
    double fs = 8192;
    size_t n = 4 * 8192;
    modal_model m;
    memset(&m, 0, sizeof m);
    m.n_modes = 2;
    m.wn[0] = 2 * M_PI * 61.7;
    m.wn[1] = 2 * M_PI * 153.2;
    m.zeta[0] = 0.015;
    m.zeta[1] = 0.03;
    double c = cos(0.61), s = sin(0.61); /* orthonormal shapes, unit masses */
    m.phi[0][0] = c, m.phi[1][0] = s, m.phi[0][1] = -s, m.phi[1][1] = c;
    double *f = malloc(n * sizeof *f), *a0 = malloc(n * sizeof *a0), *a1 = malloc(n * sizeof *a1);
    simulate(&m, 0, 0, 80.0, 0.003, 0.01, fs, n, f, a0);
    simulate(&m, 1, 0, 80.0, 0.003, 0.01, fs, n, f, a1);
    ema_frf_config cfg;
    ema_frf_config_default(&cfg, fs, n, 2);
    cfg.band_lo_hz = 20;
    cfg.band_hi_hz = 400;
    ema_frf_estimator *est;
    assert_int_equal(ema_frf_estimator_create(&est, &cfg, NULL), EMA_OK);
    const double *resp[2] = {a0, a1};
    assert_int_equal(ema_frf_estimator_push(est, f, resp, NULL, NULL), EMA_OK);
    size_t k0, nl;
    ema_frf_estimator_lines(est, &k0, &nl);
    assert_int_equal(k0, 80); /* 20 Hz at 0.25 Hz spacing */
    double complex *h = malloc(2 * nl * sizeof *h);
    assert_int_equal(ema_frf_estimator_result(est, EMA_H1, h, NULL, nl, NULL), EMA_OK);
    check_around(&m, 0, 0, h, k0, nl, fs / (double)n, 0.005, 0.5);
    check_around(&m, 1, 0, h + nl, k0, nl, fs / (double)n, 0.005, 0.5);
    free(h);
    free(f);
    free(a0);
    free(a1);
    ema_frf_estimator_destroy(est);
}

/* Several hits of different strength, no noise: H1 = H2 = Hv and coherence 1. */
static void noise_free_estimators_agree(void **state)
{
    (void)state;
    double fs = 4096;
    size_t n = 2 * 4096;
    modal_model m = sdof(120, 0.03, 1.5);
    double *f = malloc(n * sizeof *f), *a = malloc(n * sizeof *a);
    ema_frf_config cfg;
    ema_frf_config_default(&cfg, fs, n, 1);
    cfg.band_hi_hz = 1000;
    ema_frf_estimator *est;
    assert_int_equal(ema_frf_estimator_create(&est, &cfg, NULL), EMA_OK);
    for (int hit = 0; hit < 4; hit++) {
        simulate(&m, 0, 0, 50.0 + 37.0 * hit, 0.003 + 0.0004 * hit, 0.005, fs, n, f, a);
        const double *resp[1] = {a};
        assert_int_equal(ema_frf_estimator_push(est, f, resp, NULL, NULL), EMA_OK);
    }
    assert_int_equal(ema_frf_estimator_count(est), 4);
    size_t k0, nl;
    ema_frf_estimator_lines(est, &k0, &nl);
    double complex *h1 = malloc(nl * sizeof *h1), *h2 = malloc(nl * sizeof *h2),
                   *hv = malloc(nl * sizeof *hv);
    double *coh = malloc(nl * sizeof *coh);
    assert_int_equal(ema_frf_estimator_result(est, EMA_H1, h1, coh, nl, NULL), EMA_OK);
    assert_int_equal(ema_frf_estimator_result(est, EMA_H2, h2, NULL, nl, NULL), EMA_OK);
    assert_int_equal(ema_frf_estimator_result(est, EMA_HV, hv, NULL, nl, NULL), EMA_OK);
    for (size_t k = 20; k < nl; k++) { /* 10 Hz and up */
        assert_close(cabs(h2[k] - h1[k]), 0, 0, 1e-6 * cabs(h1[k]));
        assert_close(cabs(hv[k] - h1[k]), 0, 0, 1e-6 * cabs(h1[k]));
        assert_close(coh[k], 1.0, 0, 1e-6);
    }
    free(h1);
    free(h2);
    free(hv);
    free(coh);
    free(f);
    free(a);
    ema_frf_estimator_destroy(est);
}

/* Output noise: H1 stays unbiased, H2 reads high by the noise-to-signal ratio, as
 * E[H2] = H (1 + Gnn / Gxx) predicts from the known noise level. */
static void output_noise_biases_h2_not_h1(void **state)
{
    (void)state;
    double fs = 8192;
    size_t n = 8192;
    modal_model m = sdof(100, 0.05, 1.0);
    double *f = malloc(n * sizeof *f), *a = malloc(n * sizeof *a), *an = malloc(n * sizeof *an);
    simulate(&m, 0, 0, 100.0, 0.003, 0.005, fs, n, f, a);
    ema_frf_config cfg;
    ema_frf_config_default(&cfg, fs, n, 1);
    cfg.band_hi_hz = 200;
    ema_frf_estimator *est;
    assert_int_equal(ema_frf_estimator_create(&est, &cfg, NULL), EMA_OK);
    /* the noise-free spectrum, to set the noise level: white noise of variance s^2 has
     * E|N_k|^2 = s^2 n / fs^2 in this transform's scaling */
    const double *resp0[1] = {a};
    ema_frf_estimator_push(est, f, resp0, NULL, NULL);
    size_t k0, nl;
    ema_frf_estimator_lines(est, &k0, &nl);
    double complex *h1 = malloc(nl * sizeof *h1), *h2 = malloc(nl * sizeof *h2);
    ema_frf_estimator_result(est, EMA_H1, h1, NULL, nl, NULL);
    double complex F25 = 0;
    for (size_t k = 0; k < n; k++)
        F25 += f[k] * cexp(-2.0 * I * M_PI * 25.0 * (double)k / fs) / fs;
    double x25 = cabs(h1[25] * F25);
    double sigma = x25 * fs / sqrt((double)n); /* noise power = signal power at 25 Hz */
    ema_frf_estimator_reset(est);
    uint64_t rng = 0x9E3779B97F4A7C15ULL;
    int hits = 1600;
    for (int hit = 0; hit < hits; hit++) {
        for (size_t k = 0; k < n; k++)
            an[k] = a[k] + sigma * ema_test_randn(&rng);
        const double *resp[1] = {an};
        assert_int_equal(ema_frf_estimator_push(est, f, resp, NULL, NULL), EMA_OK);
    }
    ema_frf_estimator_result(est, EMA_H1, h1, NULL, nl, NULL);
    ema_frf_estimator_result(est, EMA_H2, h2, NULL, nl, NULL);
    double complex r1 = 0;
    double r2 = 0, pred = 0;
    int cnt = 0;
    for (size_t k = 15; k <= 35; k++) {
        double complex want = accelerance(&m, 0, 0, 2 * M_PI * (double)k);
        double complex Fk = 0;
        for (size_t q = 0; q < n; q++)
            Fk += f[q] * cexp(-2.0 * I * M_PI * (double)k * (double)q / fs) / fs;
        double sig = cabs(want * Fk);
        r1 += h1[k] / want;
        r2 += cabs(h2[k]) / cabs(want);
        pred += 1.0 + sigma * sigma * (double)n / (fs * fs) / (sig * sig);
        cnt++;
    }
    r1 /= cnt, r2 /= cnt, pred /= cnt;
    print_message("# mean H1/H = %.4f%+.4fi, |H2|/|H| = %.4f (theory %.4f)\n", creal(r1),
                  cimag(r1), r2, pred);
    assert_close(cabs(r1 - 1.0), 0.0, 0, 0.02);
    assert_true(r2 > 1.5);
    assert_close(r2, pred, 0.05, 0);
    free(h1);
    free(h2);
    free(f);
    free(a);
    free(an);
    ema_frf_estimator_destroy(est);
}

/* The force window keeps the pulse and drops what follows it in the force channel (noise of the
 * hammer's cable, a ringing tip: not a force on the structure): with it H1 is the closed form;
 * with the whole block taken as force it is not. */
static void force_window_drops_what_follows_the_pulse(void **state)
{
    (void)state;
    double fs = 8192, fn = 80, zeta = 0.02, mass = 2.0;
    size_t n = 4 * 8192;
    modal_model m = sdof(fn, zeta, mass);
    double *f = malloc(n * sizeof *f), *a = malloc(n * sizeof *a);
    simulate(&m, 0, 0, 150.0, 0.003, 0.01, fs, n, f, a);
    uint64_t rng = 0x2545F4914F6CDD1DULL;
    size_t end = (size_t)((0.01 + 0.003) * fs) + 1; /* the pulse is over */
    for (size_t k = end + 40; k < n; k++)
        f[k] += 0.5 * ema_test_randn(&rng); /* 0.3 % of the peak, rms */
    double err[2];
    for (int win = 0; win < 2; win++) {
        ema_frf_config cfg;
        ema_frf_config_default(&cfg, fs, n, 1);
        cfg.band_hi_hz = 400;
        if (win) {
            cfg.force_flat = end + 16;
            cfg.force_taper = 16;
        }
        ema_frf_estimator *est;
        assert_int_equal(ema_frf_estimator_create(&est, &cfg, NULL), EMA_OK);
        const double *resp[1] = {a};
        assert_int_equal(ema_frf_estimator_push(est, f, resp, NULL, NULL), EMA_OK);
        size_t k0, nl;
        ema_frf_estimator_lines(est, &k0, &nl);
        double complex *h = malloc(nl * sizeof *h);
        assert_int_equal(ema_frf_estimator_result(est, EMA_H1, h, NULL, nl, NULL), EMA_OK);
        double df = fs / (double)n;
        err[win] = 0;
        for (size_t k = 0; k < nl; k++) {
            double fl = (double)(k0 + k) * df;
            if (fabs(fl - fn) > 6 * zeta * fn)
                continue;
            double complex want = accelerance(&m, 0, 0, 2 * M_PI * fl);
            err[win] = fmax(err[win], cabs(h[k] / want - 1));
        }
        if (win)
            check_around(&m, 0, 0, h, k0, nl, df, 0.005, 0.5);
        free(h);
        ema_frf_estimator_destroy(est);
    }
    print_message("# H1 around the resonance: %.2g off with the force window, %.2g without\n",
                  err[1], err[0]);
    assert_true(err[1] < 0.005);
    assert_true(err[0] > 10 * err[1]); /* the test would see a window not applied */
    free(f);
    free(a);
}

/* An SDOF FRF's damping by linear least squares on 1/receptance = k - m w^2 + i c w. */
static double fit_sdof_damping(const double complex *h_acc, size_t k0, size_t nl, double df,
                               double fn, double bw, double *fn_fit)
{
    double sww = 0, sw = 0, s1 = 0, sr = 0, srw = 0, sci = 0, sii = 0; /* normal equations */
    for (size_t k = 0; k < nl; k++) {
        double f = (double)(k0 + k) * df;
        if (fabs(f - fn) > bw)
            continue;
        double w = 2 * M_PI * f;
        double complex rec = h_acc[k] / (-w * w);
        double complex inv = 1.0 / rec;
        double w2 = w * w;
        /* real part: k - m w^2 */
        s1 += 1, sw += w2, sww += w2 * w2, sr += creal(inv), srw += creal(inv) * w2;
        /* imag part: c w */
        sci += cimag(inv) * w, sii += w * w;
    }
    double det = s1 * sww - sw * sw;
    double kk = (sr * sww - srw * sw) / det;
    double mm = -(s1 * srw - sw * sr) / det;
    double cc = sci / sii;
    *fn_fit = sqrt(kk / mm) / (2 * M_PI);
    return cc / (2 * sqrt(kk * mm));
}

/* Exponential window: the FRF is that of the structure with zeta + 1 / (tau w), at the same
 * level (no amplitude normalisation), and removing the recorded damping restores 1 %. */
static void exponential_window_damping_and_level(void **state)
{
    (void)state;
    double fs = 4096, fn = 150, zeta = 0.01, mass = 1.2;
    size_t n = 2048; /* 0.5 s: exp(-zeta w t) = 0.009 at the end, not decayed to 0.5 % */
    modal_model m = sdof(fn, zeta, mass);
    double *f = malloc(n * sizeof *f), *a = malloc(n * sizeof *a);
    simulate(&m, 0, 0, 100.0, 0.003, 0.002, fs, n, f, a);
    ema_frf_config cfg;
    ema_frf_config_default(&cfg, fs, n, 1);
    cfg.band_hi_hz = 600;
    cfg.exp_tau_s = ema_window_exp_tau((double)n / fs, 0.05);
    cfg.decay_limit = 0.005;
    ema_frf_estimator *est;
    assert_int_equal(ema_frf_estimator_create(&est, &cfg, NULL), EMA_OK);
    const double *resp[1] = {a};
    ema_hit hit;
    memset(&hit, 0, sizeof hit);
    assert_int_equal(ema_frf_estimator_push(est, f, resp, &hit, NULL), EMA_OK);
    assert_int_equal(hit.verdict, EMA_HIT_OK); /* decayed once windowed */
    size_t k0, nl;
    ema_frf_estimator_lines(est, &k0, &nl);
    double complex *h = malloc(nl * sizeof *h);
    ema_frf_estimator_result(est, EMA_H1, h, NULL, nl, NULL);
    double dz = ema_window_exp_damping(cfg.exp_tau_s, fn);
    assert_close(dz, 1.0 / (cfg.exp_tau_s * 2 * M_PI * fn), 1e-12, 0);
    modal_model mw = sdof(fn, zeta + dz, mass);
    /* the windowed FRF is the more damped structure's FRF, at its level */
    double df = fs / (double)n;
    for (size_t k = 0; k < nl; k++) {
        double f_line = (double)(k0 + k) * df;
        if (fabs(f_line - fn) < 20.0)
            assert_close(cabs(h[k]), cabs(accelerance(&mw, 0, 0, 2 * M_PI * f_line)), 0.005, 0);
    }
    double fn_fit;
    double zeta_w = fit_sdof_damping(h, k0, nl, df, fn, 3 * 2 * (zeta + dz) * fn, &fn_fit);
    double zeta_corr = zeta_w - ema_window_exp_damping(cfg.exp_tau_s, fn_fit);
    print_message("# windowed zeta %.5f, corrected %.5f (true %.5f), fn %.3f Hz\n", zeta_w,
                  zeta_corr, zeta, fn_fit);
    assert_close(zeta_corr, zeta, 0.01, 0);
    assert_close(fn_fit, fn, 1e-3, 0);
    /* without the window the same block is rejected as not decayed */
    ema_frf_estimator_destroy(est);
    cfg.exp_tau_s = 0;
    assert_int_equal(ema_frf_estimator_create(&est, &cfg, NULL), EMA_OK);
    memset(&hit, 0, sizeof hit);
    assert_int_equal(ema_frf_estimator_push(est, f, resp, &hit, NULL), EMA_OK);
    assert_int_equal(hit.verdict, EMA_HIT_NOT_DECAYED);
    assert_int_equal(ema_frf_estimator_count(est), 0);
    free(h);
    free(f);
    free(a);
    ema_frf_estimator_destroy(est);
}

static void mobility_from_acceleration(void **state)
{
    (void)state;
    double fs = 4096;
    size_t n = 4 * 4096;
    modal_model m = sdof(90, 0.02, 1.0);
    double *f = malloc(n * sizeof *f), *a = malloc(n * sizeof *a);
    simulate(&m, 0, 0, 100.0, 0.003, 0.01, fs, n, f, a);
    int order = -1;
    ema_frf_config cfg;
    ema_frf_config_default(&cfg, fs, n, 1);
    cfg.band_lo_hz = 50;
    cfg.band_hi_hz = 130;
    cfg.diff_order = &order;
    ema_frf_estimator *est;
    assert_int_equal(ema_frf_estimator_create(&est, &cfg, NULL), EMA_OK);
    const double *resp[1] = {a};
    ema_frf_estimator_push(est, f, resp, NULL, NULL);
    size_t k0, nl;
    ema_frf_estimator_lines(est, &k0, &nl);
    double complex *h = malloc(nl * sizeof *h);
    ema_frf_estimator_result(est, EMA_H1, h, NULL, nl, NULL);
    /* mobility at resonance is real and positive: 1 / c */
    size_t kr = (size_t)llround(90.0 / (fs / (double)n)) - k0;
    assert_close(deg(h[kr]), 0.0, 0, 1.0);
    assert_close(creal(h[kr]), 1.0 / (2 * 0.02 * 2 * M_PI * 90), 0.005, 0);
    free(h);
    free(f);
    free(a);
    ema_frf_estimator_destroy(est);
}

static void pulse_too_long_is_rejected(void **state)
{
    (void)state;
    double fs = 4096;
    size_t n = 4096;
    modal_model m = sdof(100, 0.05, 1.0);
    double *f = malloc(n * sizeof *f), *a = malloc(n * sizeof *a);
    /* a 20 ms pulse: first spectral zero at 150 Hz, inside a band to 400 Hz */
    simulate(&m, 0, 0, 100.0, 0.020, 0.005, fs, n, f, a);
    ema_frf_config cfg;
    ema_frf_config_default(&cfg, fs, n, 1);
    cfg.band_hi_hz = 400;
    cfg.pulse_drop_db = 20;
    ema_frf_estimator *est;
    assert_int_equal(ema_frf_estimator_create(&est, &cfg, NULL), EMA_OK);
    const double *resp[1] = {a};
    ema_hit hit;
    memset(&hit, 0, sizeof hit);
    ema_frf_estimator_push(est, f, resp, &hit, NULL);
    assert_int_equal(hit.verdict, EMA_HIT_PULSE_TOO_LONG);
    assert_non_null(strstr(hit.reason, "dB down"));
    /* a 3 ms pulse passes */
    simulate(&m, 0, 0, 100.0, 0.003, 0.005, fs, n, f, a);
    memset(&hit, 0, sizeof hit);
    ema_frf_estimator_push(est, f, resp, &hit, NULL);
    assert_int_equal(hit.verdict, EMA_HIT_OK);
    free(f);
    free(a);
    ema_frf_estimator_destroy(est);
}

static void bad_configurations(void **state)
{
    (void)state;
    ema_frf_config cfg;
    ema_frf_estimator *est;
    ema_error err;
    ema_frf_config_default(&cfg, 1000, 1024, 1);
    cfg.band_hi_hz = 600;
    assert_int_equal(ema_frf_estimator_create(&est, &cfg, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "Nyquist"));
    ema_frf_config_default(&cfg, 1000, 8, 1);
    assert_int_equal(ema_frf_estimator_create(&est, &cfg, &err), EMA_EINVAL);
    ema_frf_config_default(&cfg, 1000, 1024, 1);
    assert_int_equal(ema_frf_estimator_create(&est, &cfg, NULL), EMA_OK);
    double complex h[1];
    assert_int_equal(ema_frf_estimator_result(est, EMA_H1, h, NULL, 1, &err), EMA_ENODATA);
    ema_frf_estimator_destroy(est);
    ema_frf_estimator_destroy(NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(sdof_h1_matches_closed_form),
        cmocka_unit_test(two_dof_h1_matches_closed_form),
        cmocka_unit_test(noise_free_estimators_agree),
        cmocka_unit_test(output_noise_biases_h2_not_h1),
        cmocka_unit_test(force_window_drops_what_follows_the_pulse),
        cmocka_unit_test(exponential_window_damping_and_level),
        cmocka_unit_test(mobility_from_acceleration),
        cmocka_unit_test(pulse_too_long_is_rejected),
        cmocka_unit_test(bad_configurations),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
