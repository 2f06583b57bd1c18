/* FRF estimation against closed-form responses of 1- and 2-DOF systems: the estimator alone, and
 * whole campaign runs on recordings written here (half-sine hits at 5120 Hz, not what `ema
 * simulate` makes) with every processing setting left to the data. */
#include <complex.h>
#include <sndfile.h>
#include <string.h>

#include "ema_test.h"
#include "ema/campaign.h"
#include "ema/frf.h"
#include "ema/recording.h"
#include "ema/uff.h"
#include "ema/window.h"
#include "frf_private.h"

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

/* ---- campaign runs with the settings chosen from the data ---------------------------------- */

static char tmpdir[256];

/* Displacement and velocity of a unit-mass mode driven by the half-sine f(t) = F0 sin(pi t / T)
 * on [0, T], closed form (sin(W t) = (e^{iWt} - e^{-iWt}) / 2i, same convolution as above). */
static void mode_response_halfsine(double wn, double zeta, double F0, double T, double t,
                                   double *x, double *v)
{
    if (t <= 0) {
        *x = *v = 0;
        return;
    }
    double wd = wn * sqrt(1 - zeta * zeta);
    double complex lam = -zeta * wn + I * wd, lamc = conj(lam);
    double W = M_PI / T;
    const double complex mu[2] = {I * W, -I * W};
    const double complex c[2] = {1.0 / (2.0 * I), -1.0 / (2.0 * I)};
    double complex xs = 0, vs = 0;
    for (int q = 0; q < 2; q++) {
        double complex a = seg(lam, mu[q], t, T), b = seg(lamc, mu[q], t, T);
        xs += c[q] * (a - b);
        vs += c[q] * (lam * a - lamc * b);
    }
    *x = creal(F0 * xs / (2.0 * I * wd));
    *v = creal(F0 * vs / (2.0 * I * wd));
}

/* |F(f)| / F(0) of a half-sine pulse of length T: |cos(pi f T)| / |1 - (2 f T)^2|. */
static double halfsine_level(double f, double T)
{
    double u = 2.0 * f * T;
    if (fabs(u - 1.0) < 1e-9)
        return M_PI / 4.0;
    return fabs(cos(M_PI * f * T) / (1.0 - u * u));
}

/* First frequency where the half-sine's spectrum falls drop_db below its 0 Hz level. */
static double halfsine_drop_hz(double T, double drop_db)
{
    double lim = pow(10.0, -drop_db / 20.0), lo = 0, hi = 1.0 / T;
    while (halfsine_level(hi, T) >= lim)
        hi *= 1.01;
    /* the level falls monotonically up to its first zero at 1.5 / T */
    for (int it = 0; it < 200; it++) {
        double mid = 0.5 * (lo + hi);
        if (halfsine_level(mid, T) >= lim)
            lo = mid;
        else
            hi = mid;
    }
    return 0.5 * (lo + hi);
}

/* Driving-point accelerance of unit-mass modes with residues phi2[r], at the Laplace variable s:
 * sum phi2 s^2 / (s^2 + 2 zeta wn s + wn^2). */
static double complex accelerance_s(const modal_model *m, const double *phi2, double complex s)
{
    double complex h = 0;
    for (int r = 0; r < m->n_modes; r++)
        h += phi2[r] * s * s / (s * s + 2.0 * m->zeta[r] * m->wn[r] * s + m->wn[r] * m->wn[r]);
    return h;
}

typedef struct {
    double fs_hz;
    double pulse_s;
    double rec_s;            /* recording length */
    int n_hits;
    double first_hit_s, period_s;
    double force_scale;      /* physical value (N) of a sample of 1.0 */
    double extra_pulse_s;    /* > 0: a small second pulse this long after the first hit */
    double extra_level;      /* its size against the hit's */
} rec_plan;

/* A 2-channel float WAV: force (stored as N / force_scale) and the acceleration of the modes,
 * exact at every sample. */
static void write_recording(const char *path, const rec_plan *rp, const modal_model *m,
                            const double *phi2)
{
    size_t n = (size_t)llround(rp->rec_s * rp->fs_hz);
    double *inter = calloc(2 * n, sizeof *inter);
    assert_non_null(inter);
    for (int h = 0; h < rp->n_hits + (rp->extra_pulse_s > 0); h++) {
        int extra = h == rp->n_hits;
        double t0 = extra ? rp->first_hit_s + rp->extra_pulse_s : rp->first_hit_s + h * rp->period_s;
        double F0 = extra ? 180.0 * rp->extra_level : 180.0 * (1.0 + 0.13 * h);
        for (size_t k = 0; k < n; k++) {
            double t = (double)k / rp->fs_hz - t0;
            if (t < 0)
                continue;
            double f = t <= rp->pulse_s ? F0 * sin(M_PI * t / rp->pulse_s) : 0.0, a = 0;
            for (int r = 0; r < m->n_modes; r++) {
                double x, v;
                mode_response_halfsine(m->wn[r], m->zeta[r], F0, rp->pulse_s, t, &x, &v);
                a += phi2[r] * (f - 2.0 * m->zeta[r] * m->wn[r] * v - m->wn[r] * m->wn[r] * x);
            }
            inter[2 * k] += f / rp->force_scale;
            inter[2 * k + 1] += a;
        }
    }
    SF_INFO info;
    memset(&info, 0, sizeof info);
    info.samplerate = (int)rp->fs_hz;
    info.channels = 2;
    info.format = SF_FORMAT_WAV | SF_FORMAT_DOUBLE;
    SNDFILE *sf = sf_open(path, SFM_WRITE, &info);
    assert_non_null(sf);
    assert_int_equal(sf_writef_double(sf, inter, (sf_count_t)n), (sf_count_t)n);
    sf_close(sf);
    free(inter);
}

/* A campaign of n_rec recordings with the processing block `processing` ("" = none); recording
 * i hits node 1, or node i + 1 with its own pulse length pulse_s[i] when pulse_s is not NULL. */
static ema_campaign *campaign_nodes(const char *name, int n_rec, const rec_plan *rp0,
                                    const double *pulse_s, const modal_model *m,
                                    const double *phi2, const char *processing)
{
    char path[600];
    snprintf(path, sizeof path, "%s/%s.json", tmpdir, name);
    FILE *fp = fopen(path, "w");
    assert_non_null(fp);
    fprintf(fp, "{\"format\": \"ema-campaign-1\", \"frf_type\": \"accelerance\",\n"
                " \"points\": [{\"node\": 1, \"label\": \"P\"}");
    for (int i = 1; pulse_s && i < n_rec; i++)
        fprintf(fp, ", {\"node\": %d}", i + 1);
    fprintf(fp, "],\n"
                " \"channels\": [{\"channel\": 1, \"quantity\": \"force\", \"unit\": \"N\", "
                "\"scale\": %.17g},\n"
                "  {\"channel\": 2, \"quantity\": \"acceleration\", \"unit\": \"m/s^2\", "
                "\"node\": 1, \"scale\": 1}],\n \"recordings\": [",
            rp0->force_scale);
    for (int i = 0; i < n_rec; i++) {
        char rec[700];
        snprintf(rec, sizeof rec, "%s/%s-%d.wav", tmpdir, name, i + 1);
        rec_plan rp = *rp0;
        if (pulse_s)
            rp.pulse_s = pulse_s[i];
        write_recording(rec, &rp, m, phi2);
        fprintf(fp, "%s{\"file\": \"%s-%d.wav\", \"excitation_node\": %d}", i ? ", " : "", name,
                i + 1, pulse_s ? i + 1 : 1);
    }
    fprintf(fp, "]%s%s}\n", processing[0] ? ", \"processing\": " : "", processing);
    fclose(fp);
    ema_campaign *c = NULL;
    ema_error err;
    if (ema_campaign_read(path, &c, &err) != EMA_OK)
        fail_msg("%s", err.detail);
    return c;
}

static ema_campaign *campaign_of(const char *name, int n_rec, const rec_plan *rp,
                                 const modal_model *m, const double *phi2,
                                 const char *processing)
{
    return campaign_nodes(name, n_rec, rp, NULL, m, phi2, processing);
}

static int is_7_smooth(size_t n)
{
    for (size_t p = 2; p <= 7; p++)
        while (n > 1 && n % p == 0)
            n /= p;
    return n == 1;
}

/* Errors of the FRF against H(i w + 1/tau): the worst relative error over the lines from f_lo Hz,
 * and the worst absolute error over the lines from 1 Hz against the largest |H|. (Below some
 * 20 Hz an accelerance is so small that the aliases of the unfiltered half-sine, about 2e-4 of
 * H at fs times F(0), dominate it.) */
static double frf_errors(const ema_frf_set *set, const modal_model *m, const double *phi2,
                         double tau_s, double f_lo, double *f_worst, double *abs_err)
{
    double worst = 0, shift = tau_s > 0 ? 1.0 / tau_s : 0.0, hmax = 0, amax = 0;
    *f_worst = 0;
    for (size_t k = 0; k < set->n_freq; k++) {
        double f = ema_frf_set_freq(set, k);
        if (f < 1.0)
            continue;
        double complex want = accelerance_s(m, phi2, I * 2.0 * M_PI * f + shift);
        hmax = fmax(hmax, cabs(want));
        amax = fmax(amax, cabs(set->h[k] - want));
        double e = cabs(set->h[k] - want) / cabs(want);
        if (f >= f_lo && e > worst)
            worst = e, *f_worst = f;
    }
    *abs_err = amax / hmax;
    return worst;
}

static modal_model two_modes(double zeta0, double zeta1, double *phi2)
{
    modal_model m;
    memset(&m, 0, sizeof m);
    m.n_modes = 2;
    m.wn[0] = 2 * M_PI * 61.3;
    m.wn[1] = 2 * M_PI * 147.9;
    m.zeta[0] = zeta0;
    m.zeta[1] = zeta1;
    phi2[0] = 0.41;
    phi2[1] = 0.23;
    return m;
}

/* Hits every 2.5 s from 0.2 s in 7.5 s: 11801 frames fit every hit (a prime). No processing
 * block: the block is the largest 2^a 3^b 5^c 7^d length within them, the band ends where the
 * half-sine's spectrum is 20 dB down, no exponential window (the modes decay), and the FRF is the
 * closed form. */
static void halfsine_campaign_defaults_from_data(void **state)
{
    (void)state;
    double phi2[2];
    modal_model m = two_modes(0.021, 0.034, phi2);
    rec_plan rp = {5120, 0.006, 7.5, 3, 0.2, 2.5, 250.0, 0, 0};
    ema_campaign *c = campaign_of("halfsine", 2, &rp, &m, phi2, "");
    ema_frf_set *set = NULL;
    ema_frf_report *rep = NULL;
    ema_error err;
    if (ema_frf_run(c, NULL, &set, &rep, &err) != EMA_OK)
        fail_msg("%s", err.detail);
    /* the block: every hit has 2.305 s (11801 frames) up to the next block or the file end */
    size_t room = (size_t)((2.3 + 0.005) * 5120);
    assert_int_equal(rep->block_room, room);
    assert_true(rep->block_from_data);
    size_t want_len = room;
    while (!is_7_smooth(want_len))
        want_len--;
    print_message("# block %zu frames (room %zu), line spacing %.5f Hz\n", rep->block_len, room,
                  rep->df_hz);
    assert_int_equal(rep->block_len, want_len);
    assert_close(set->df_hz, 5120.0 / (double)want_len, 1e-12, 0);
    for (int i = 0; i < 2; i++)
        assert_int_equal(rep->recordings[i].n_accepted, 3);
    /* the band: where |F(f)| / F(0) of a 6 ms half-sine is 20 dB down */
    double f20 = halfsine_drop_hz(0.006, 20.0), df = set->df_hz;
    print_message("# band 0-%.3f Hz from the data; the half-sine is 20 dB down at %.3f Hz\n",
                  rep->band_hi_hz, f20);
    assert_true(rep->band_from_data);
    /* within a line, give or take the aliases of the sampled pulse (a tenth of a line) */
    assert_true(rep->band_hi_hz <= f20 + 0.1 * df && rep->band_hi_hz > f20 - df);
    assert_close(ema_frf_set_freq(set, set->n_freq - 1), rep->band_hi_hz, 1e-12, 0);
    assert_close(set->f0_hz, 0.0, 0, 0);
    assert_close(rep->band_drop_hz, rep->band_hi_hz + df, 1e-9, 0);
    assert_true(rep->band_edge_db >= -20.0 && rep->band_edge_db < -19.5);
    /* the rule is recorded in the set, and in ID line 3 of every FRF of the UFF file */
    assert_close(set->band_drop_db, 20.0, 0, 0);
    char uff[700];
    snprintf(uff, sizeof uff, "%s/halfsine.uff", tmpdir);
    assert_int_equal(ema_uff_write_frf_set(uff, set, 0, &err), EMA_OK);
    FILE *fu = fopen(uff, "r");
    assert_non_null(fu);
    char line[256];
    int n_id = 0, n_frf = 0;
    while (fgets(line, sizeof line, fu)) {
        n_id += strcmp(line, "ema band_drop_db=2.0000000000000000e+01\n") == 0;
        n_frf += strncmp(line, "accelerance node", 16) == 0;
    }
    fclose(fu);
    assert_int_equal(n_frf, 1);
    assert_int_equal(n_id, n_frf);
    /* no exponential window: the modes decay in the block */
    assert_true(rep->exp_window_from_data);
    assert_close(rep->exp_tau_s, 0.0, 0, 0);
    assert_close(set->exp_window_tau_s, 0.0, 0, 0);
    /* the FRF against the closed form, every line from 5 Hz to the band's end */
    double fw, ea, e = frf_errors(set, &m, phi2, 0.0, 20.0, &fw, &ea);
    print_message("# FRF against the closed form: worst relative error %.2e at %.1f Hz from 20 Hz, "
                  "worst error %.2e of max |H| from 1 Hz\n", e, fw, ea);
    assert_true(e < 0.01);
    assert_true(ea < 1e-3);
    for (size_t k = 0; k < set->n_freq; k++)
        if (ema_frf_set_freq(set, k) >= 5.0)
            assert_close(set->coherence[k], 1.0, 0, 1e-6);
    ema_frf_set_free(set);
    ema_frf_report_free(rep);
    ema_campaign_free(c);
}

/* One hit per recording: the block runs to the file end (as long as fits, FFT-friendly). */
static void one_hit_per_recording(void **state)
{
    (void)state;
    double phi2[2];
    modal_model m = two_modes(0.02, 0.03, phi2);
    rec_plan rp = {5120, 0.006, 3.0, 1, 0.31, 0, 1.0, 0, 0};
    ema_campaign *c = campaign_of("onehit", 3, &rp, &m, phi2, "");
    ema_frf_set *set = NULL;
    ema_frf_report *rep = NULL;
    ema_error err;
    if (ema_frf_run(c, NULL, &set, &rep, &err) != EMA_OK)
        fail_msg("%s", err.detail);
    size_t n = 3 * 5120, start = (size_t)llround(0.31 * 5120) + 1 - (size_t)llround(0.005 * 5120);
    print_message("# block %zu frames of %zu recorded after the block start\n", rep->block_len,
                  rep->block_room);
    assert_true(rep->block_room <= n - start + 1 && rep->block_room + 2 >= n - start);
    assert_true(is_7_smooth(rep->block_len) && rep->block_len <= rep->block_room);
    for (size_t k = rep->block_len + 1; k <= rep->block_room; k++)
        assert_false(is_7_smooth(k));
    double fw, ea, e = frf_errors(set, &m, phi2, 0.0, 20.0, &fw, &ea);
    print_message("# FRF against the closed form: worst relative error %.2e at %.1f Hz from 20 Hz, "
                  "worst error %.2e of max |H| from 1 Hz\n", e, fw, ea);
    assert_true(e < 0.01);
    assert_true(ea < 1e-3);
    ema_frf_set_free(set);
    ema_frf_report_free(rep);
    ema_campaign_free(c);
}

/* A lightly damped mode that has not decayed by the block end: the default is the weakest
 * exponential window that makes it decay, and the FRF is then exactly the structure's with every
 * pole moved left by 1/tau: H(i w + 1/tau). */
static void undecayed_responses_get_an_exponential_window(void **state)
{
    (void)state;
    double phi2[2];
    modal_model m = two_modes(0.0019, 0.03, phi2);
    rec_plan rp = {5120, 0.006, 7.5, 3, 0.2, 2.5, 250.0, 0, 0};
    ema_campaign *c = campaign_of("undecayed", 1, &rp, &m, phi2, "");
    ema_frf_set *set = NULL;
    ema_frf_report *rep = NULL;
    ema_error err;
    if (ema_frf_run(c, NULL, &set, &rep, &err) != EMA_OK)
        fail_msg("%s", err.detail);
    print_message("# tail without window %.1f %% of the peak; window to %.4f, tau %.4f s\n",
                  100 * rep->tail_worst, rep->exp_window_end, rep->exp_tau_s);
    /* without a window the tail is well above the 2 % limit: exp(-zeta w T) = 0.19 */
    assert_true(rep->tail_worst > 0.05);
    assert_true(rep->exp_window_from_data);
    assert_true(rep->exp_window_end >= 0.01 && rep->exp_window_end < 0.5);
    assert_close(rep->exp_tau_s, -rep->block_s / log(rep->exp_window_end), 1e-12, 0);
    assert_close(set->exp_window_tau_s, rep->exp_tau_s, 0, 0);
    /* the next hits come 2.5 s later, while the first still rings: they are not measured */
    const ema_frf_recording_report *r = &rep->recordings[0];
    assert_int_equal(r->n_found, 3);
    assert_int_equal(r->n_accepted, 1);
    assert_int_equal(r->hits[0].verdict, EMA_HIT_OK);
    for (int h = 1; h < 3; h++) {
        print_message("# hit %d: %s\n", h + 1, r->hits[h].reason);
        assert_int_equal(r->hits[h].verdict, EMA_HIT_NOT_AT_REST);
    }
    /* windowed to 1 % of the peak, the block's truncation is the error left: within a few % of
     * H around each mode, 2.5 % of the largest |H| anywhere */
    double fw, ea, e = frf_errors(set, &m, phi2, rep->exp_tau_s, 20.0, &fw, &ea);
    print_message("# FRF against H(i w + 1/tau): worst relative error %.2e at %.1f Hz from 20 Hz, "
                  "worst error %.2e of max |H|\n", e, fw, ea);
    assert_true(ea < 0.025);
    for (int r = 0; r < 2; r++) {
        double fn = m.wn[r] / (2 * M_PI), zw = m.zeta[r] + 1.0 / (rep->exp_tau_s * m.wn[r]);
        double worst = 0;
        for (size_t k = 0; k < set->n_freq; k++) {
            double f = ema_frf_set_freq(set, k);
            if (fabs(f - fn) > 3 * zw * fn)
                continue;
            double complex want = accelerance_s(&m, phi2, I * 2 * M_PI * f + 1.0 / rep->exp_tau_s);
            worst = fmax(worst, cabs(set->h[k] - want) / cabs(want));
        }
        print_message("# mode at %.1f Hz (windowed damping ratio %.4f): worst relative error "
                      "%.2e\n", fn, zw, worst);
        assert_true(worst < 0.03);
    }
    /* and not the unwindowed one: at the lightly damped peak they differ by the added damping */
    double ew = frf_errors(set, &m, phi2, 0.0, 20.0, &fw, &ea);
    assert_true(ew > 0.5);
    /* a window given in the campaign is honoured */
    ema_frf_set_free(set);
    ema_frf_report_free(rep);
    ema_campaign_free(c);
    c = campaign_of("undecayed-given", 1, &rp, &m, phi2, "{\"exp_window_end\": 0.02}");
    assert_int_equal(ema_frf_run(c, NULL, &set, &rep, &err), EMA_OK);
    assert_false(rep->exp_window_from_data);
    assert_close(rep->exp_tau_s, -rep->block_s / log(0.02), 1e-12, 0);
    ema_frf_set_free(set);
    ema_frf_report_free(rep);
    ema_campaign_free(c);
}

/* With a band given, hits whose pulse is too long for it are rejected, and every recording is
 * still examined (the table lists them all); without a band the same recordings give the band of
 * their pulse. */
static void pulse_check_only_against_a_given_band(void **state)
{
    (void)state;
    double phi2[2];
    modal_model m = two_modes(0.02, 0.03, phi2);
    rec_plan rp = {5120, 0.006, 3.0, 1, 0.3, 0, 1.0, 0, 0};
    ema_campaign *c = campaign_of("band", 3, &rp, &m, phi2, "{\"band_hz\": [0, 1000]}");
    ema_frf_set *set = NULL;
    ema_frf_report *rep = NULL;
    ema_error err;
    assert_int_equal(ema_frf_run(c, NULL, &set, &rep, &err), EMA_ENODATA);
    print_message("# %s\n", err.detail);
    assert_null(set);
    assert_non_null(strstr(err.detail, "band-1.wav: no accepted hit"));
    assert_non_null(strstr(err.detail, "pulse too long for the band"));
    assert_non_null(strstr(err.detail, "2 more recordings without an accepted hit"));
    for (int i = 0; i < 3; i++) {
        assert_true(rep->recordings[i].read);
        assert_int_equal(rep->recordings[i].n_found, 1);
        assert_int_equal(rep->recordings[i].hits[0].verdict, EMA_HIT_PULSE_TOO_LONG);
    }
    ema_frf_report_free(rep);
    ema_campaign_free(c);
    c = campaign_of("band", 3, &rp, &m, phi2, "{\"pulse_drop_db\": 10}");
    assert_int_equal(ema_frf_run(c, NULL, &set, &rep, &err), EMA_OK);
    double f10 = halfsine_drop_hz(0.006, 10.0);
    print_message("# band 0-%.3f Hz at 10 dB; the half-sine is 10 dB down at %.3f Hz\n",
                  rep->band_hi_hz, f10);
    assert_true(rep->band_hi_hz <= f10 + 0.1 * rep->df_hz && rep->band_hi_hz > f10 - rep->df_hz);
    ema_frf_set_free(set);
    ema_frf_report_free(rep);
    ema_campaign_free(c);
}

/* A second pulse below the trigger level but above double_hit_level, with a force channel whose
 * samples are not in newtons (scale 250): a double hit, whatever the scale. */
static void double_hit_found_at_any_force_scale(void **state)
{
    (void)state;
    double phi2[2];
    modal_model m = two_modes(0.02, 0.03, phi2);
    rec_plan rp = {5120, 0.006, 7.5, 3, 0.2, 2.5, 250.0, 0.4, 0.08};
    ema_campaign *c = campaign_of("double", 1, &rp, &m, phi2, "");
    ema_frf_set *set = NULL;
    ema_frf_report *rep = NULL;
    ema_error err;
    assert_int_equal(ema_frf_run(c, NULL, &set, &rep, &err), EMA_OK);
    const ema_frf_recording_report *r = &rep->recordings[0];
    assert_int_equal(r->n_found, 3);
    assert_int_equal(r->n_accepted, 2);
    assert_int_equal(r->hits[0].verdict, EMA_HIT_DOUBLE);
    print_message("# %s\n", r->hits[0].reason);
    /* the check reports where the second pulse first exceeds 5 % of the first's peak: on its
     * rise, 398.3 ms after the first peak */
    assert_non_null(strstr(r->hits[0].reason, "double hit: second pulse 398."));
    ema_frf_set_free(set);
    ema_frf_report_free(rep);
    ema_campaign_free(c);
}

/* Pulses of different lengths at different points, the first recording's much the longest: the
 * band ends where the mean over the points of |F(f)|^2 / F(0)^2 of the half-sines falls 20 dB
 * (closed form), also when it lies far above the first recording's own 20 dB point. */
static void band_from_pulses_of_several_lengths(void **state)
{
    (void)state;
    double phi2[2];
    modal_model m = two_modes(0.02, 0.03, phi2);
    rec_plan rp = {5120, 0.006, 3.0, 1, 0.3, 0, 1.0, 0, 0};
    const double T[4] = {0.012, 0.0031, 0.0027, 0.0035};
    ema_campaign *c = campaign_nodes("pulses", 4, &rp, T, &m, phi2, "");
    ema_frf_set *set = NULL;
    ema_frf_report *rep = NULL;
    ema_error err;
    if (ema_frf_run(c, NULL, &set, &rep, &err) != EMA_OK)
        fail_msg("%s", err.detail);
    /* the mean of the normalised spectra of the sampled half-sines (summed directly at the
     * sample instants of the recordings; the continuous ones differ by their aliases, ~1e-3 of
     * F(0) for a 2.7 ms pulse at 5120 Hz), its first line 20 dB down */
    double f = 0, lim = 0.01, df = rep->df_hz;
    for (size_t k = 1;; k++) {
        double mean = 0;
        for (int i = 0; i < 4; i++) {
            double complex s0 = 0, sk = 0;
            for (long q = 0; q < 5120; q++) {
                double t = (double)q / 5120.0 - 0.3;
                if (t < 0 || t > T[i])
                    continue;
                double v = sin(M_PI * t / T[i]);
                s0 += v;
                sk += v * cexp(-2.0 * I * M_PI * (double)k * df * (double)q / 5120.0);
            }
            mean += creal(sk * conj(sk)) / creal(s0 * conj(s0)) / 4;
        }
        if (mean < lim) {
            f = (double)(k - 1) * df;
            break;
        }
    }
    double f_own = halfsine_drop_hz(T[0], 20.0);
    print_message("# band 0-%.3f Hz; the mean of the four half-sine spectra is last within 20 dB "
                  "at %.3f Hz (the first recording's alone to %.2f Hz)\n", rep->band_hi_hz, f,
                  f_own);
    assert_true(f > 2.0 * f_own);
    assert_close(rep->band_hi_hz, f, 1e-9, 0);
    assert_close(ema_frf_set_freq(set, set->n_freq - 1), rep->band_hi_hz, 1e-12, 0);
    assert_int_equal(set->n_frf, 4);
    /* each FRF against the closed form from 20 Hz up to where its own pulse is 20 dB down, within
     * 0.5 % plus a bound of the aliases of the unfiltered pulse: sum over n = +-1, +-2 of
     * |H(f + n fs)| E(f + n fs) / |F(f)|, E(f) = 1 / |1 - (2 f T)^2| the envelope of |F| / F(0)
     * (about 1e-3 for a 3 ms pulse at 5120 Hz) */
    for (int i = 0; i < 4; i++) {
        double top = fmin(halfsine_drop_hz(T[i], 20.0), rep->band_hi_hz), worst = 0, fw = 0;
        for (size_t k = 0; k < set->n_freq; k++) {
            double fk = ema_frf_set_freq(set, k);
            if (fk < 20.0 || fk > top)
                continue;
            double complex want = accelerance_s(&m, phi2, I * 2.0 * M_PI * fk);
            double alias = 0;
            for (int n = -2; n <= 2; n++) {
                double fa = fabs(fk + n * 5120.0), u = 2.0 * fa * T[i];
                if (n != 0)
                    alias += cabs(accelerance_s(&m, phi2, I * 2.0 * M_PI * fa)) /
                             fabs(1.0 - u * u) / halfsine_level(fk, T[i]);
            }
            double e = cabs(set->h[k + (size_t)i * set->n_freq] - want) /
                       (0.005 * cabs(want) + alias);
            if (e > worst)
                worst = e, fw = fk;
        }
        print_message("# FRF %d (pulse %.2f ms): worst error %.2f of the bound at %.1f Hz, 20 Hz to "
                      "%.1f Hz\n", i + 1, 1e3 * T[i], worst, fw, top);
        assert_true(worst < 1.0);
    }
    ema_frf_set_free(set);
    ema_frf_report_free(rep);
    ema_campaign_free(c);
}

/* A 34-point campaign of the independent generator (tests/gen/ringgen: the continuous ring,
 * 45 dB SNR, 3 hits every 2.5 s, half-sines of 1.35-1.65 ms), with no processing block. The band
 * is checked against the force spectrum computed here by direct summation around each pulse and
 * against the 20 dB points of the shortest and longest pulse; the FRFs against the closed-form
 * FRFs ringgen writes on the same lines. */
static void ringgen_campaign_without_processing(void **state)
{
    (void)state;
    const char *gen = getenv("EMA_RINGGEN");
    if (!gen) {
        print_message("# EMA_RINGGEN not set: the generator is not built\n");
        skip();
    }
    char dir[600], path[800], cmd[2400];
    snprintf(dir, sizeof dir, "%s/ring", tmpdir);
    snprintf(cmd, sizeof cmd, "'%s' campaign -o '%s' >/dev/null", gen, dir);
    assert_int_equal(system(cmd), 0);
    snprintf(path, sizeof path, "%s/campaign.json", dir);
    ema_campaign *c = NULL;
    ema_error err;
    assert_int_equal(ema_campaign_read(path, &c, &err), EMA_OK);
    ema_frf_set *set = NULL;
    ema_frf_report *rep = NULL;
    if (ema_frf_run(c, NULL, &set, &rep, &err) != EMA_OK)
        fail_msg("%s", err.detail);
    assert_int_equal(rep->n_recordings, 34);
    for (int i = 0; i < 34; i++) {
        assert_int_equal(rep->recordings[i].n_found, 3);
        assert_int_equal(rep->recordings[i].n_accepted, 3);
    }
    assert_true(rep->block_from_data && is_7_smooth(rep->block_len));
    for (size_t k = rep->block_len + 1; k <= rep->block_room; k++)
        assert_false(is_7_smooth(k));
    assert_close(rep->exp_tau_s, 0.0, 0, 0);
    /* the force spectrum, by direct summation over 5 ms before to 15 ms after each peak: per
     * recording |F|^2 summed over the hits and normalised to its 0 Hz value, then averaged over
     * the recordings (the noise in those 20 ms is not the noise in the stage's force window: a
     * few lines apart) */
    double df = rep->df_hz;
    size_t n_lines = (size_t)(1200.0 / df);
    double *mean = calloc(n_lines, sizeof *mean), *one = calloc(n_lines, sizeof *one);
    assert_non_null(mean);
    assert_non_null(one);
    for (size_t i = 0; i < c->n_recordings; i++) {
        ema_recording *r = NULL;
        assert_int_equal(ema_recording_read(c->recordings[i].file, 0, &r, NULL), EMA_OK);
        const double *f = r->data;
        size_t n = r->n_frames, pre = (size_t)(0.005 * r->fs_hz), post = (size_t)(0.015 * r->fs_hz);
        double fmax_n = 0;
        for (size_t k = 0; k < n; k++)
            fmax_n = fmax(fmax_n, fabs(f[k]));
        memset(one, 0, n_lines * sizeof *one);
        int hits = 0;
        for (size_t k = 1; k + post < n; k++) {
            if (!(fabs(f[k]) >= 0.1 * fmax_n && fabs(f[k - 1]) < 0.1 * fmax_n) || k < pre)
                continue;
            size_t pk = k;
            for (size_t q = k; q < k + post / 4; q++)
                if (fabs(f[q]) > fabs(f[pk]))
                    pk = q;
            size_t a = pk - pre, b = pk + post;
            double off = 0;
            for (size_t q = a; q < a + pre / 2; q++)
                off += f[q];
            off /= (double)(pre / 2);
            for (size_t line = 0; line < n_lines; line++) {
                double complex s = 0, rot = cexp(-2.0 * I * M_PI * (double)line * df / r->fs_hz),
                               ph = 1.0;
                for (size_t q = a; q < b; q++, ph *= rot)
                    s += (f[q] - off) * ph;
                one[line] += creal(s * conj(s));
            }
            hits++;
            k = b;
        }
        assert_int_equal(hits, 3);
        for (size_t line = 0; line < n_lines; line++)
            mean[line] += one[line] / one[0] / (double)c->n_recordings;
        ema_recording_free(r);
    }
    size_t cross = 0;
    for (size_t line = 1; line < n_lines && !cross; line++)
        if (mean[line] < 0.01)
            cross = line;
    free(mean);
    free(one);
    double f_lo = halfsine_drop_hz(1.65e-3, 20.0), f_hi = halfsine_drop_hz(1.35e-3, 20.0);
    print_message("# block %zu frames, band 0-%.3f Hz from the data; the directly summed force "
                  "spectrum is 20 dB down at %.3f Hz; half-sines of 1.65 and 1.35 ms at %.1f and "
                  "%.1f Hz\n", rep->block_len, rep->band_hi_hz, (double)cross * df, f_lo, f_hi);
    assert_true(cross > 0);
    assert_close(rep->band_hi_hz, (double)(cross - 1) * df, 0, 2.5 * df);
    assert_true(rep->band_hi_hz > f_lo && rep->band_hi_hz < f_hi);
    /* the closed-form FRFs on the same lines (from line 1: ringgen starts above 0 Hz) */
    char ref_dir[700];
    snprintf(ref_dir, sizeof ref_dir, "%s/ring-frf", tmpdir);
    snprintf(cmd, sizeof cmd,
             "'%s' frf -o '%s' --snr-db inf --df %.17g --f-lo %.17g --f-hi %.17g >/dev/null", gen,
             ref_dir, df, df, rep->band_hi_hz + 0.5 * df);
    assert_int_equal(system(cmd), 0);
    snprintf(path, sizeof path, "%s/frf.uff", ref_dir);
    ema_frf_set *ref = NULL;
    if (ema_uff_read_frf_set(path, &ref, &err) != EMA_OK)
        fail_msg("%s", err.detail);
    assert_int_equal(ref->n_freq, set->n_freq - 1);
    double worst = 0, sum = 0;
    int compared = 0, worst_i = -1;
    for (size_t i = 0; i < ref->n_frf; i++) {
        size_t j;
        for (j = 0; j < set->n_frf; j++)
            if (set->resp_node[j] == ref->resp_node[i] && set->ref_node[j] == ref->ref_node[i])
                break;
        assert_true(j < set->n_frf);
        double num = 0, den = 0, nz = 0;
        for (size_t k = 0; k < ref->n_freq; k++) {
            double f = (double)(k + 1) * df;
            double complex h = ref->h[k + i * ref->n_freq], g = set->h[k + 1 + j * set->n_freq];
            nz += cabs(h);
            if (f < 20.0)
                continue;
            num += creal((g - h) * conj(g - h));
            den += creal(h * conj(h));
        }
        if (nz == 0)
            continue; /* the fixed rim */
        double e = sqrt(num / den);
        sum += e;
        if (e > worst)
            worst = e, worst_i = (int)i;
        compared++;
    }
    print_message("# %d FRFs against the closed form, 20 Hz to the band's end: relative L2 mean "
                  "%.4f, worst %.4f (response %d, excitation %d)\n", compared, sum / compared,
                  worst, ref->resp_node[worst_i], ref->ref_node[worst_i]);
    assert_int_equal(compared, 68);
    assert_true(worst < 0.03);
    ema_frf_set_free(ref);
    ema_frf_set_free(set);
    ema_frf_report_free(rep);
    ema_campaign_free(c);
}

static int setup_campaigns(void **state)
{
    (void)state;
    return ema_test_tmpdir(tmpdir, sizeof tmpdir) ? 0 : -1;
}

/* The largest magnitude of a strided channel, its ties and the scaled copy (the per-hit pass of
 * the campaign run) against a plain loop over the samples, to the bit: quantised data (many ties,
 * negative zeros, the largest magnitude several times in different pieces, or first reached late),
 * every stride from 1 to 5, lengths around the piece and vector sizes, folded whole and in random
 * pieces, with and without the window factor; the vector and the scalar versions alike. */
static void extreme_fold_matches_a_sample_loop(void **state)
{
    (void)state;
    uint64_t rng = 0x9E3779B97F4A7C15ULL;
    enum { NMAX = 1400, STMAX = 5 };
    double *x = malloc(NMAX * STMAX * sizeof *x), *w = malloc(NMAX * sizeof *w);
    double *t = malloc(NMAX * sizeof *t), *tr = malloc(NMAX * sizeof *tr);
    assert_non_null(x);
    assert_non_null(w);
    assert_non_null(t);
    assert_non_null(tr);
    size_t cases = 0;
    for (int it = 0; it < 3000; it++) {
        size_t n = it < 40 ? (size_t)it : (size_t)(ema_test_rand(&rng) * NMAX);
        size_t st = 1 + (size_t)(ema_test_rand(&rng) * STMAX);
        int kind = it % 4;
        for (size_t i = 0; i < n * st; i++) {
            double u = ema_test_rand(&rng) * 2 - 1;
            /* 0: few levels (ties everywhere), 1: continuous, 2: rising, 3: zeros and -0 */
            x[i] = kind == 0 ? floor(u * 4) / 4
                   : kind == 1 ? u * 1e3
                   : kind == 2 ? u * (double)i
                               : (u < 0 ? -0.0 : 0.0) + (ema_test_rand(&rng) < 0.01 ? u : 0.0);
        }
        for (size_t i = 0; i < n; i++)
            w[i] = ema_test_rand(&rng);
        double m = kind == 3 ? 0.0 : ema_test_rand(&rng) - 0.5, sc = 3.0 * ema_test_rand(&rng) - 1;
        /* the plain loop */
        double xmax = 0, peak = 0;
        size_t ties = 0;
        for (size_t i = 0; i < n; i++) {
            double a = fabs(x[i * st]);
            if (a > xmax)
                xmax = a, ties = 0;
            ties += a == xmax;
        }
        for (int use_w = 0; use_w < 2; use_w++) {
            peak = 0;
            for (size_t i = 0; i < n; i++) {
                tr[i] = use_w ? (x[i * st] - m) * sc * w[i] : (x[i * st] - m) * sc;
                peak = fabs(tr[i]) > peak ? fabs(tr[i]) : peak;
            }
            for (int vec = 0; vec < 2; vec++)
                for (int pieces = 0; pieces < 2; pieces++) {
                    ema_extreme e = {0, 0}, ec = {0, 0};
                    double pk = 0, got = 0, gotc = 0;
                    memset(t, 0xff, NMAX * sizeof *t);
                    for (size_t i = 0; i < n;) {
                        size_t len = pieces ? 1 + (size_t)(ema_test_rand(&rng) * 600) : n;
                        if (len > n - i)
                            len = n - i;
                        const double *wi = use_w ? w + i : NULL;
                        double a = vec ? ema_extreme_fold(&e, x + i * st, st, len)
                                       : ema_extreme_fold_scalar(&e, x + i * st, st, len);
                        double b = vec ? ema_extreme_fold_copy(&ec, x + i * st, st, len, m, sc,
                                                               wi, t + i, &pk)
                                       : ema_extreme_fold_copy_scalar(&ec, x + i * st, st, len,
                                                                      m, sc, wi, t + i, &pk);
                        got = a > got ? a : got;
                        gotc = b > gotc ? b : gotc;
                        i += len;
                    }
                    cases++;
                    if (e.xmax != xmax || e.ties != ties || ec.xmax != xmax || ec.ties != ties ||
                        got != xmax || gotc != xmax || pk != peak ||
                        memcmp(t, tr, n * sizeof *t) != 0)
                        fail_msg("n %zu stride %zu kind %d w %d vector %d pieces %d: largest %g "
                                 "(%zu ties), copied %g (%zu), peak %g; expected %g (%zu), %g",
                                 n, st, kind, use_w, vec, pieces, e.xmax, e.ties, ec.xmax,
                                 ec.ties, pk, xmax, ties, peak);
                }
        }
    }
    print_message("# %zu spans folded, each as a plain loop gives it\n", cases);
    free(x);
    free(w);
    free(t);
    free(tr);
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
        cmocka_unit_test(halfsine_campaign_defaults_from_data),
        cmocka_unit_test(one_hit_per_recording),
        cmocka_unit_test(undecayed_responses_get_an_exponential_window),
        cmocka_unit_test(pulse_check_only_against_a_given_band),
        cmocka_unit_test(double_hit_found_at_any_force_scale),
        cmocka_unit_test(band_from_pulses_of_several_lengths),
        cmocka_unit_test(ringgen_campaign_without_processing),
        cmocka_unit_test(extreme_fold_matches_a_sample_loop),
    };
    return cmocka_run_group_tests(tests, setup_campaigns, NULL);
}
