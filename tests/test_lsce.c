/* LSCE, stabilization, selection and LSFD on FRFs of analytic modal models (independent truth:
 * the model's poles and shapes) and on noisy virtual ring tests of the independent generator
 * (tests/gen/ringgen.c: the continuous tire, its true modes), the indicators in closed form, the
 * polynomial root finder against the companion matrix's eigenvalues, and the three known
 * pitfalls: a zoom band's own time step, the wrapped impulse-response tail, high model orders. */
#include <lapacke.h>
#include <string.h>
#include <unistd.h>
#include "modal_testmodel.h"
#include "modal_private.h"
#include "ring_truth.h"
#include "ema_test.h"
#include "ema.h"

typedef struct errs {
    double freq, damp, mac, scale; /* worst relative frequency and damping error, worst MAC, */
    size_t n_found;                /* worst |mass-normalisation factor - 1|; modes found */
} errs;

/* Identify with LSCE (or pLSCF) + automatic selection + LSFD; compare the modes of the model
 * inside band (lo, hi) with the identified ones. */
static errs identify(const ema_frf_set *s, const test_model *m, const ema_modal_config *cfg,
                     int plscf, ema_mode_set **out)
{
    ema_stab_diagram *d = NULL;
    ema_error err;
    (void)plscf;
    ema_status st = ema_lsce_poles(s, cfg, &d, &err);
    if (st)
        print_error("poles: %s\n", err.detail);
    assert_int_equal(st, EMA_OK);
    double complex *lam = NULL;
    size_t n = 0;
    st = ema_stab_select(d, NULL, &lam, &n, &err);
    assert_int_equal(st, EMA_OK);
    ema_lsfd_result *fit = NULL;
    assert_int_equal(ema_lsfd_fit(s, cfg->band_hz, lam, n, 1, &fit, &err), EMA_OK);
    ema_mode_set *ms = NULL;
    assert_int_equal(ema_modal_modes(s, fit, plscf ? "plscf" : "lsce", &ms, &err), EMA_OK);
    errs e = {0, 0, 1, 0, ms->n_modes};
    for (size_t k = 0; k < ms->n_modes; k++)
        print_message("# found %.3f Hz, zeta %.5f, MPC %.3f\n", ms->modes[k].frequency_hz,
                      ms->modes[k].damping_ratio, ms->modes[k].mpc);
    for (size_t r = 0; r < m->n_modes; r++) {
        if (m->f_hz[r] < d->band_hz[0] || m->f_hz[r] > d->band_hz[1])
            continue;
        size_t k = tm_nearest(ms, m->f_hz[r]);
        double fe = fabs(ms->modes[k].frequency_hz - m->f_hz[r]) / m->f_hz[r];
        double de = fabs(ms->modes[k].damping_ratio - m->zeta[r]) / m->zeta[r];
        double mac = tm_mac(m, r, ms, k);
        double num = 0, den = 0;
        for (size_t j = 0; j < ms->n_dof; j++) {
            double t = m->phi[r][ms->dof_node[j] - 1];
            num += creal(ms->modes[k].shape[j]) * t;
            den += t * t;
        }
        double sc = fabs(fabs(num / den) - 1);
        print_message("# %7.3f Hz: f %.3f Hz (%.4f %%), zeta %.5f (%.2f %%), MAC %.6f, scale %.4f\n",
                      m->f_hz[r], ms->modes[k].frequency_hz, 100 * fe, ms->modes[k].damping_ratio,
                      100 * de, mac, sc);
        if (fe > e.freq) e.freq = fe;
        if (de > e.damp) e.damp = de;
        if (mac < e.mac) e.mac = mac;
        if (sc > e.scale) e.scale = sc;
    }
    free(lam);
    ema_lsfd_result_free(fit);
    ema_stab_diagram_free(d);
    if (out)
        *out = ms;
    else
        ema_mode_set_free(ms);
    return e;
}

static size_t modes_in(const test_model *m, double lo, double hi)
{
    size_t n = 0;
    for (size_t r = 0; r < m->n_modes; r++)
        n += m->f_hz[r] >= lo && m->f_hz[r] <= hi;
    return n;
}

/* Noise claims hold over seeds, not for one: each SNR is run with NSEED noise seeds, and the
 * median and the worst of the errors are asserted. The bounds come from a run over 40 other
 * seeds (the figures in each test's comment): a bound on the median sits near the 90th
 * percentile of the single-seed errors, a bound on the worst about 1.5 times their largest. */
enum { NSEED = 6 };

typedef struct seed_errs {
    double freq[NSEED], damp[NSEED], mac[NSEED], scale[NSEED];
    int exact; /* seeds that found the model's modes and nothing else */
} seed_errs;

static seed_errs over_seeds(const test_model *truth, const test_model *m, double snr_db,
                            uint64_t seed0)
{
    seed_errs se = {{0}, {0}, {0}, {0}, 0};
    for (int i = 0; i < NSEED; i++) {
        ema_frf_set *s = tm_make(truth, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, snr_db, 0,
                                 seed0 + (uint64_t)i);
        ema_modal_config cfg = ema_modal_config_default();
        cfg.band_hz[0] = 20;
        cfg.band_hz[1] = 330;
        cfg.order_max = 40;
        print_message("# SNR %g dB, seed %llu\n", snr_db, (unsigned long long)(seed0 + i));
        ema_mode_set *ms = NULL;
        errs e = identify(s, m, &cfg, 0, &ms);
        se.freq[i] = e.freq, se.damp[i] = e.damp, se.mac[i] = e.mac, se.scale[i] = e.scale;
        se.exact += e.n_found == truth->n_modes;
        assert_string_equal(ms->scaling, "mass-normalised");
        for (size_t r = 0; snr_db >= 40 && r < m->n_modes; r++) { /* the model's modes: MPC */
            size_t k = tm_nearest(ms, m->f_hz[r]);
            if (ms->modes[k].mpc < 0.99)
                fail_msg("seed %d: mode at %.3f Hz: MPC %.4f", i, m->f_hz[r], ms->modes[k].mpc);
        }
        ema_mode_set_free(ms);
        ema_frf_set_free(s);
    }
    return se;
}

/* worst of v (largest, or smallest with lowest = 1) and the median */
static void claim(const char *what, double *v, int lowest, double med_bound, double worst_bound)
{
    double worst = v[0];
    for (int i = 1; i < NSEED; i++)
        worst = lowest ? fmin(worst, v[i]) : fmax(worst, v[i]);
    double med = ema_test_median(v, NSEED);
    print_message("# %s: median %.5g (bound %.5g), worst %.5g (bound %.5g) over %d seeds\n", what,
                  med, med_bound, worst, worst_bound, NSEED);
    if (lowest ? !(med > med_bound && worst > worst_bound) : !(med < med_bound && worst < worst_bound))
        fail_msg("%s: median %.4g, worst %.4g: expected %s %.4g and %.4g", what, med, worst,
                 lowest ? "above" : "below", med_bound, worst_bound);
}

/* 40 dB, band 20-330 Hz: every mode, the pair 0.5 % apart resolved. 40 seeds: frequency error
 * median 6e-5, largest 1.6e-4; damping 0.8 %, 2.1 %; MAC 0.9998, lowest 0.9993; mass
 * normalisation 0.6 %, 2 %; a spurious seventh mode in 6 of the 40. */
static void snr40_full_band(void **state)
{
    (void)state;
    test_model m = tm_default();
    seed_errs se = over_seeds(&m, &m, 40, 5011);
    claim("40 dB frequency error", se.freq, 0, 1.3e-4, 3e-4);
    claim("40 dB damping error", se.damp, 0, 0.015, 0.035);
    claim("40 dB MAC", se.mac, 1, 0.9995, 0.998);
    claim("40 dB mass-normalisation error", se.scale, 0, 0.012, 0.035);
    print_message("# 40 dB: the model's modes and nothing else in %d of %d seeds\n", se.exact,
                  NSEED);
    assert_true(2 * se.exact >= NSEED); /* 34 of the 40 */
}

/* 30 dB: every mode; 20 dB: the two separated middle modes (at 20 dB the pair 0.5 % apart is
 * not resolved and the 281 Hz mode is lost). 40 seeds at 30 dB: frequency error median 2.2e-4,
 * largest 5.4e-4; damping 3.6 %, 8.7 %; MAC 0.9974, lowest 0.987. At 20 dB: 2.2e-4, 8.7e-4;
 * 2.2 %, 3.9 %; lowest MAC 0.9995. */
static void snr30_and_20(void **state)
{
    (void)state;
    test_model m = tm_default();
    seed_errs se = over_seeds(&m, &m, 30, 5023);
    claim("30 dB frequency error", se.freq, 0, 4e-4, 8e-4);
    claim("30 dB damping error", se.damp, 0, 0.065, 0.13);
    claim("30 dB MAC", se.mac, 1, 0.993, 0.98);
    test_model sep = m; /* compare the separated modes only */
    sep.n_modes = 0;
    for (size_t r = 0; r < m.n_modes; r++)
        if (r == 3 || r == 4) {
            sep.f_hz[sep.n_modes] = m.f_hz[r];
            sep.zeta[sep.n_modes] = m.zeta[r];
            memcpy(sep.phi[sep.n_modes], m.phi[r], sizeof m.phi[r]);
            sep.n_modes++;
        }
    se = over_seeds(&m, &sep, 20, 5124);
    claim("20 dB frequency error", se.freq, 0, 5e-4, 1.3e-3);
    claim("20 dB damping error", se.damp, 0, 0.035, 0.06);
    claim("20 dB MAC", se.mac, 1, 0.9995, 0.998);
}

/* A band starting far above 0 Hz: the band's own time step must be used (with the full axis's
 * step, frequencies come out about 1 % high). */
static void zoom_band_above_zero(void **state)
{
    (void)state;
    test_model m = tm_default();
    ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, 40, 0, 31);
    ema_modal_config cfg = ema_modal_config_default();
    cfg.band_hz[0] = 130;
    cfg.band_hz[1] = 320;
    cfg.order_max = 30;
    errs e = identify(s, &m, &cfg, 0, NULL);
    assert_int_equal(e.n_found, modes_in(&m, 130, 320));
    assert_true(e.freq < 5e-4);
    assert_true(e.damp < 0.02);
    assert_true(e.mac > 0.999);
    ema_frf_set_free(s);
}

/* Worst relative frequency and damping errors of the model's poles inside (lo, hi) Hz among
 * n poles lam (data poles, no window): each model pole against the nearest. */
static void pole_errors(const test_model *m, const double complex *lam, size_t n, double lo,
                        double hi, double *fe, double *de)
{
    *fe = 0, *de = 0;
    for (size_t r = 0; r < m->n_modes; r++) {
        if (m->f_hz[r] < lo || m->f_hz[r] > hi)
            continue;
        double complex t = tm_pole(m, r);
        size_t best = 0;
        for (size_t j = 1; j < n; j++)
            if (cabs(lam[j] - t) < cabs(lam[best] - t))
                best = j;
        double f = fabs(cabs(lam[best]) - cabs(t)) / cabs(t);
        double d = fabs(-creal(lam[best]) / cabs(lam[best]) - m->zeta[r]) / m->zeta[r];
        if (f > *fe) *fe = f;
        if (d > *de) *de = d;
    }
}

/* Impulse responses of the band [k0, k0 + N) of every FRF of s, as the library defines them
 * (h[n] = (1/N) sum_k H(f_lo + k df) e^{+2 pi i k n / N}), by a direct DFT: ir[n + i N]. */
static double complex *band_ir(const ema_frf_set *s, size_t k0, size_t N)
{
    double complex *tw = malloc(N * sizeof *tw), *ir = calloc(N * s->n_frf, sizeof *ir);
    assert_non_null(tw);
    assert_non_null(ir);
    for (size_t k = 0; k < N; k++)
        tw[k] = cexp(2 * M_PI * I * (double)k / (double)N);
    for (size_t i = 0; i < s->n_frf; i++)
        for (size_t n = 0; n < N; n++) {
            double complex acc = 0;
            for (size_t k = 0; k < N; k++)
                acc += s->h[k0 + k + i * s->n_freq] * tw[(k * n) % N];
            ir[n + i * N] = acc / (double)N;
        }
    free(tw);
    return ir;
}

/* The circularly wrapped tail: the second half of the band's impulse response is its negative-
 * time part (the band-edge truncation), not a continuation of the decay. Fitting it (the whole
 * response, ir_fraction 1) biases the damping of the mode nearest the band edge; the early
 * half does not. Both variants run on the same FRFs, only ir_fraction differs. */
static void wrapped_tail_left_out(void **state)
{
    (void)state;
    test_model m = tm_default();
    ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, 40, 0, 37);
    ema_modal_config cfg = ema_modal_config_default();
    cfg.band_hz[0] = 40;
    cfg.band_hz[1] = 156; /* 152.7 Hz: 3.3 Hz (0.9 half-power bandwidths) from the edge */
    cfg.order_min = 12;
    cfg.order_max = 24;
    double fe[2], de[2];
    for (int v = 0; v < 2; v++) {
        cfg.ir_fraction = v == 0 ? 0.5 : 1.0;
        ema_stab_diagram *d = NULL;
        assert_int_equal(ema_lsce_poles(s, &cfg, &d, NULL), EMA_OK);
        /* the highest order's poles */
        size_t a = d->n_poles;
        while (a > 0 && d->poles[a - 1].order == d->poles[d->n_poles - 1].order)
            a--;
        double complex lam[64];
        size_t n = 0;
        for (size_t j = a; j < d->n_poles && n < 64; j++)
            lam[n++] = d->poles[j].lambda;
        test_model edge = m;
        edge.n_modes = 0;
        for (size_t r = 0; r < m.n_modes; r++)
            if (fabs(m.f_hz[r] - 152.7) < 0.1) {
                edge.f_hz[0] = m.f_hz[r], edge.zeta[0] = m.zeta[r], edge.n_modes = 1;
            }
        pole_errors(&edge, lam, n, 40, 156, &fe[v], &de[v]);
        ema_stab_diagram_free(d);
    }
    print_message("# 152.7 Hz mode, band 40-156 Hz, order 24: early half of the response: "
                  "f %.4f %%, zeta %.2f %%; whole (wrapped) response: f %.4f %%, zeta %.2f %%\n",
                  100 * fe[0], 100 * de[0], 100 * fe[1], 100 * de[1]);
    assert_true(fe[0] < 5e-4);
    assert_true(de[0] < 0.03);
    /* measured: 2.25 % (early half) against 5.85 % (whole response); seeds 38-42: 0.6-2.2 %
     * against 4.6-6.2 % */
    assert_true(de[1] > 0.04 && de[1] > 2 * de[0]);
    ema_frf_set_free(s);
}

/* High model orders on noisy FRFs: order 150 (polyreference) still gives every pole. */
static void high_order_accuracy(void **state)
{
    (void)state;
    test_model m = tm_default();
    ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, 40, 0, 41);
    ema_modal_config cfg = ema_modal_config_default();
    cfg.band_hz[0] = 20;
    cfg.band_hz[1] = 330;
    cfg.order_min = 150;
    cfg.order_max = 150;
    ema_stab_diagram *d = NULL;
    assert_int_equal(ema_lsce_poles(s, &cfg, &d, NULL), EMA_OK);
    for (size_t r = 0; r < m.n_modes; r++) {
        double complex lam;
        assert_int_equal(ema_stab_pick(d, &m.f_hz[r], 1, &lam, NULL), EMA_OK);
        double complex t = tm_pole(&m, r);
        double fe = fabs(cabs(lam) - cabs(t)) / cabs(t);
        double de = fabs(-creal(lam) / cabs(lam) - m.zeta[r]) / m.zeta[r];
        print_message("# order 150, %.3f Hz: f err %.4f %%, zeta err %.2f %%\n", m.f_hz[r],
                      100 * fe, 100 * de);
        assert_true(fe < 5e-4);
        assert_true(de < 0.02);
    }
    ema_stab_diagram_free(d);
    ema_frf_set_free(s);
}

/* Explicit normal equations at high order: X^H X c = X^H y of the same least-squares problem,
 * formed explicitly and solved by Cholesky, have a condition number beyond 1e16 (LAPACK's
 * estimate), and their poles are off, while the library's QR solution of the identical problem
 * (scalar common denominator, every FRF, no compression) stays accurate. */
static void normal_equations_pitfall(void **state)
{
    (void)state;
    test_model m = tm_default();
    /* 160 dB: FRFs clean to double precision, where the regressor's columns are nearly
     * dependent beyond the number of modes */
    ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, 160, 0, 41);
    ema_modal_config cfg = ema_modal_config_default();
    cfg.band_hz[0] = 20;
    cfg.band_hz[1] = 330;
    const int P_ORD = 80;
    cfg.order_min = P_ORD;
    cfg.order_max = P_ORD;
    cfg.polyreference = 0;
    cfg.max_virtual = (int)s->n_frf;
    ema_stab_diagram *d = NULL;
    assert_int_equal(ema_lsce_poles(s, &cfg, &d, NULL), EMA_OK);
    double complex *lq = malloc(d->n_poles * sizeof *lq);
    for (size_t j = 0; j < d->n_poles; j++)
        lq[j] = d->poles[j].lambda;
    double fq, dq;
    pole_errors(&m, lq, d->n_poles, 20, 330, &fq, &dq);

    /* The naive variant, built here: same band, samples, rows and unknowns. */
    size_t k0 = 80, N = 1241; /* 20 .. 330 Hz at 0.25 Hz */
    assert_close(ema_frf_set_freq(s, k0), 20, 0, 1e-9);
    double complex *ir = band_ir(s, k0, N);
    const size_t p = (size_t)P_ORD, skip = 1, L = N / 2 - skip, nf = s->n_frf;
    const size_t rows = nf * (L - p);
    double complex *X = malloc(rows * (p + 1) * sizeof *X);
    assert_non_null(X);
    for (size_t i = 0; i < nf; i++)
        for (size_t t = p; t < L; t++) {
            size_t row = i * (L - p) + (t - p);
            const double complex *y = ir + i * N + skip;
            for (size_t j = 1; j <= p; j++)
                X[row + (j - 1) * rows] = y[t - j];
            X[row + p * rows] = y[t];
        }
    double complex *G = calloc(p * (p + 1), sizeof *G); /* [X^H X | X^H y], p x (p + 1) */
    for (size_t c = 0; c <= p; c++)
        for (size_t r = 0; r < p; r++) {
            double complex acc = 0;
            for (size_t k = 0; k < rows; k++)
                acc += conj(X[k + r * rows]) * X[k + c * rows];
            G[r + c * p] = acc;
        }
    double anorm = 0; /* 1-norm of the Hermitian matrix */
    for (size_t c = 0; c < p; c++) {
        double col = 0;
        for (size_t r = 0; r < p; r++)
            col += cabs(G[r + c * p]);
        if (col > anorm)
            anorm = col;
    }
    lapack_int info = LAPACKE_zpotrf(LAPACK_COL_MAJOR, 'U', (lapack_int)p, G, (lapack_int)p);
    double rcond = 0, fn = INFINITY, dn = INFINITY;
    if (info == 0) {
        assert_int_equal(LAPACKE_zpocon(LAPACK_COL_MAJOR, 'U', (lapack_int)p, G, (lapack_int)p,
                                        anorm, &rcond), 0);
        double complex *c = G + p * p;
        assert_int_equal(LAPACKE_zpotrs(LAPACK_COL_MAJOR, 'U', (lapack_int)p, 1, G,
                                        (lapack_int)p, c, (lapack_int)p), 0);
        /* companion matrix of y[t] = sum_j c_j y[t-j] */
        double complex *comp = calloc(p * p, sizeof *comp), *z = malloc(p * sizeof *z);
        for (size_t j = 0; j < p; j++)
            comp[j * p] = c[j];
        for (size_t r = 1; r < p; r++)
            comp[r + (r - 1) * p] = 1;
        assert_true(LAPACKE_zgeev(LAPACK_COL_MAJOR, 'N', 'N', (lapack_int)p, comp, (lapack_int)p,
                                  z, NULL, 1, NULL, 1) >= 0);
        double dt = 1.0 / ((double)N * s->df_hz);
        for (size_t r = 0; r < p; r++) {
            double ang = carg(z[r]);
            if (ang < 0)
                ang += 2 * M_PI;
            z[r] = log(cabs(z[r])) / dt + I * (ang / dt + 2 * M_PI * 20);
        }
        pole_errors(&m, z, p, 20, 330, &fn, &dn);
        free(comp), free(z);
    }
    print_message("# order %zu, %zu x %zu regressor: normal equations rcond %.3g (cond %.3g%s), "
                  "poles f %.4f %%, zeta %.2f %%; QR f %.4f %%, zeta %.2f %%\n",
                  p, rows, p, rcond, rcond > 0 ? 1 / rcond : INFINITY,
                  info ? ", Cholesky failed" : "", 100 * fn, 100 * dn, 100 * fq, 100 * dq);
    /* measured: Cholesky of the normal matrix fails (not numerically positive definite; at
     * 140 dB it succeeds with cond 2e16 and its poles are still right), QR 0.0000 % / 0.00 % */
    assert_true(info != 0 || rcond < 1e-16); /* condition number beyond 1e16 */
    assert_true(fq < 1e-5);
    assert_true(dq < 1e-3);
    free(X), free(G), free(ir), free(lq);
    ema_stab_diagram_free(d);
    ema_frf_set_free(s);
}

/* The exponential window adds 1/(tau w) of damping; identification removes it. */
static void exp_window_removed(void **state)
{
    (void)state;
    test_model m = tm_default();
    ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, 40, 1.0, 43);
    ema_modal_config cfg = ema_modal_config_default();
    cfg.band_hz[0] = 20;
    cfg.band_hz[1] = 330;
    cfg.order_max = 40;
    errs e = identify(s, &m, &cfg, 0, NULL);
    assert_int_equal(e.n_found, m.n_modes);
    assert_true(e.freq < 5e-4);
    assert_true(e.damp < 0.02);
    ema_frf_set_free(s);
}

/* One reference, receptance, no polyreference: the scalar common denominator. */
static void single_reference_receptance(void **state)
{
    (void)state;
    test_model m = tm_default();
    m.n_ref = 1;
    ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_RECEPTANCE, 40, 0, 47);
    ema_modal_config cfg = ema_modal_config_default();
    cfg.band_hz[0] = 20;
    cfg.band_hz[1] = 330;
    cfg.order_max = 40;
    errs e = identify(s, &m, &cfg, 0, NULL);
    assert_int_equal(e.n_found, m.n_modes);
    assert_true(e.freq < 5e-4);
    assert_true(e.damp < 0.15); /* one reference: the close pair is 8 % off in damping */
    assert_true(e.mac > 0.98);
    ema_frf_set_free(s);
}

/* The roots of the matrix polynomial by the Ehrlich-Aberth iteration (the poles of every order
 * after the first) are the eigenvalues of the block companion matrix (LAPACK zgeev): random
 * coefficients, m = 1, 2 and 3, from estimates on a circle and from perturbed roots. */
static void aberth_roots_are_companion_eigenvalues(void **state)
{
    (void)state;
    uint64_t seed = 977;
    const size_t ms[] = {1, 2, 3}, ps[] = {7, 30, 20};
    for (int c = 0; c < 3; c++) {
        size_t m = ms[c], p = ps[c], n = p * m;
        double complex *C = malloc(n * m * sizeof *C), *comp = calloc(n * n, sizeof *comp);
        double complex *ev = malloc(n * sizeof *ev), *w = malloc(n * sizeof *w);
        assert_non_null(C), assert_non_null(comp), assert_non_null(ev), assert_non_null(w);
        for (size_t i = 0; i < n * m; i++)
            C[i] = (ema_test_randn(&seed) + I * ema_test_randn(&seed)) * 0.4 / sqrt((double)p);
        for (size_t j = 0; j < p; j++)
            for (size_t a = 0; a < m; a++)
                for (size_t b = 0; b < m; b++)
                    comp[a + (j * m + b) * n] = C[(j * m + a) + b * n];
        for (size_t r = m; r < n; r++)
            comp[r + (r - m) * n] = 1;
        assert_int_equal(LAPACKE_zgeev(LAPACK_COL_MAJOR, 'N', 'N', (lapack_int)n, comp,
                                       (lapack_int)n, ev, NULL, 1, NULL, 1), 0);
        for (int start = 0; start < 2; start++) {
            for (size_t k = 0; k < n; k++)
                w[k] = start == 0 ? 1.3 * cexp(I * (6.283185307179586 * ((double)k + 0.5) /
                                                     (double)n + 0.4))
                                  : ev[k] * (1 + 0.01 * (ema_test_randn(&seed) +
                                                         I * ema_test_randn(&seed)));
            assert_int_equal(ema_lsce_aberth(w, C, n, p, m), 0);
            /* every eigenvalue has a root within 1e-8 relative, and vice versa (a matching) */
            double worst = 0;
            for (size_t k = 0; k < n; k++) {
                double b1 = INFINITY, b2 = INFINITY;
                for (size_t j = 0; j < n; j++) {
                    if (cabs(w[k] - ev[j]) < b1)
                        b1 = cabs(w[k] - ev[j]);
                    if (cabs(ev[k] - w[j]) < b2)
                        b2 = cabs(ev[k] - w[j]);
                }
                if (b1 / cabs(w[k]) > worst)
                    worst = b1 / cabs(w[k]);
                if (b2 / cabs(ev[k]) > worst)
                    worst = b2 / cabs(ev[k]);
            }
            print_message("# m %zu, p %zu, start %d: worst relative distance to an eigenvalue "
                          "%.2g\n", m, p, start, worst);
            assert_true(worst < 1e-8);
        }
        free(C), free(comp), free(ev), free(w);
    }
}

/* Identify the default way (LSCE orders 2..60, automatic selection, LSFD) on a ringgen test:
 * 34 tread points x tread and sidewall responses, 601 lines 20-320 Hz, noise snr_db below each
 * FRF's RMS; score against the lines of the truth in 40-300 Hz that are separated from every
 * other line by their half-power bandwidths (ring_separated), found within 0.2 % in frequency
 * and 10 % in damping. Returns 0, or -1 when the generator is not available. */
static int ring_run(int seed, double snr_db, const char *extra, ring_score *sc)
{
    char dir[256], args[768], path[512], msg[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(args, sizeof args, "frf -o '%s' --seed %d --snr-db %g --no-rim %s", dir, seed, snr_db,
             extra ? extra : "");
    if (ring_generate(args)) {
        ring_remove_dir(dir);
        return -1;
    }
    ring_truth *t = malloc(sizeof *t);
    assert_non_null(t);
    assert_int_equal(ring_truth_read(dir, t), 0);
    snprintf(path, sizeof path, "%s/frf.uff", dir);
    ema_mode_set *ms = NULL;
    if (ring_lsce_modes(path, &ms, msg, sizeof msg))
        print_error("%s: %s\n", path, msg);
    assert_non_null(ms);
    *sc = ring_score_modes(t, ms, 40, 300, 0.002, 0.10);
    print_message("# ringgen seed %d, %g dB%s%s: %zu of %zu separated lines (worst %.3f %%, "
                  "%.1f %%), %zu modes in 40-300 Hz, %zu noise, %zu more than 0.5 %% from a line\n",
                  seed, snr_db, extra ? " " : "", extra ? extra : "", sc->found, sc->lines,
                  100 * sc->worst_f, 100 * sc->worst_d, sc->in_band, sc->spurious, sc->off_line);
    ema_mode_set_free(ms);
    free(t);
    ring_remove_dir(dir);
    return 0;
}

/* Noisy ring tests (35 and 55 dB, three seeds): LSCE finds the separated lines. Measured: 10 of
 * 10 in each run, worst 0.016 % and 1.5 % (35 dB), no noise mode; LSCE predicting forward found
 * 6 of 10 at 35 dB (same-direction n = 6 and the opposite-direction n = 8-10 at 229-275 Hz
 * missed; at 45 dB those poles were stable in frequency and damping, but their shape vectors had
 * a MAC of 0.06-0.6 with the true shapes, so no cluster held a stable pole). */
static void ring_separated_lines(void **state)
{
    (void)state;
    const double snr[] = {35, 55};
    size_t found = 0, lines = 0;
    for (int c = 0; c < 2; c++)
        for (int seed = 1; seed <= 3; seed++) {
            ring_score sc;
            if (ring_run(seed, snr[c], NULL, &sc)) {
                print_message("# EMA_RINGGEN not set: skipped\n");
                skip();
            }
            assert_true(sc.lines >= 8); /* the truth has 10 such lines at its defaults */
            assert_true(10 * sc.found >= 7 * sc.lines);
            assert_true(sc.spurious <= 2);
            found += sc.found, lines += sc.lines;
        }
    /* over the seeds and both levels: at least 90 % */
    assert_true(10 * found >= 9 * lines);
}

/* The close pair at 30 dB with the default orders (2..60) of ema modes, eight seeds: all six
 * modes in every seed, the damping of the pair's 91.2 Hz mode (0.7 %, 0.5 % below its partner)
 * within 4 % on average and 8 % at worst. Predicting backward biases that damping low, forward
 * high, by as much: over seeds 1001-1100 the error is -2.6 % +- 1.2 % backward and +2.5 % +- 1.8 %
 * forward (mean |error| 2.59 % and 2.66 %, largest 6.2 % both), but forward finds the six modes in
 * only 60 of the 100 seeds (6 of these 8). At orders 2..40 (snr30_and_20) the bias is -4.6 % and
 * +4.2 %: a single seed's 5.4 % against 3.6 % is that spread, not a change of the estimator. */
static void close_pair_default_orders(void **state)
{
    (void)state;
    const test_model m = tm_default();
    const int n_seed = 8;
    double sum = 0, worst = 0;
    for (int i = 0; i < n_seed; i++) {
        ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, 30, 0,
                                 5301 + (uint64_t)i);
        assert_non_null(s);
        ema_modal_config cfg = ema_modal_config_default();
        cfg.band_hz[0] = 20;
        cfg.band_hz[1] = 330;
        ema_mode_set *ms = NULL;
        errs e = identify(s, &m, &cfg, 0, &ms);
        assert_int_equal(e.n_found, m.n_modes);
        size_t k = tm_nearest(ms, m.f_hz[1]);
        double de = fabs(ms->modes[k].damping_ratio - m.zeta[1]) / m.zeta[1];
        print_message("# seed %d: %.3f Hz mode's damping %.5f (%.2f %% off)\n", 5301 + i,
                      m.f_hz[1], ms->modes[k].damping_ratio, 100 * de);
        sum += de;
        worst = fmax(worst, de);
        ema_mode_set_free(ms);
        ema_frf_set_free(s);
    }
    print_message("# mean %.2f %%, worst %.2f %% over %d seeds\n", 100 * sum / n_seed, 100 * worst,
                  n_seed);
    assert_true(sum / n_seed < 0.04);
    assert_true(worst < 0.08);
}

/* Modes of a ringgen FRF file by LSCE (orders 2..60; roots by the Ehrlich-Aberth iteration, or
 * with companion = 1 every order's by zgeev), the automatic selection and LSFD. */
static ema_mode_set *ring_modes_by(const char *uff_path, int companion)
{
    ema_frf_set *s = NULL;
    ema_stab_diagram *d = NULL;
    ema_lsfd_result *fit = NULL;
    double complex *lam = NULL;
    size_t n = 0;
    ema_mode_set *ms = NULL;
    ema_error err;
    assert_int_equal(ema_uff_read_frf_set(uff_path, &s, &err), EMA_OK);
    ema_status st = companion ? ema_lsce_poles_companion(s, NULL, &d, &err)
                              : ema_lsce_poles(s, NULL, &d, &err);
    assert_int_equal(st, EMA_OK);
    assert_int_equal(ema_stab_select(d, NULL, &lam, &n, &err), EMA_OK);
    assert_int_equal(ema_lsfd_fit(s, NULL, lam, n, 1, &fit, &err), EMA_OK);
    assert_int_equal(ema_modal_modes(s, fit, "lsce", &ms, &err), EMA_OK);
    ema_lsfd_result_free(fit);
    free(lam);
    ema_stab_diagram_free(d);
    ema_frf_set_free(s);
    return ms;
}

/* The benchmark's noise-free ring test (ringgen frf --seed 1 --snr-db inf --no-rim): the roots
 * by the Ehrlich-Aberth iteration give the modes that the companion matrix's eigenvalues give
 * (the same count, each within 3e-6 in frequency and 1e-4 in damping; measured 6e-7 and 3.5e-6,
 * the largest in the crowd below), each of the 11 separated lines of the truth in 20-320 Hz
 * within 1e-7 and 1e-5 (measured 1.4e-9 and 5.5e-8, with either root finder). Of the 31 lines more than 0.1 % from every other, both find 29 within 0.1 %: the two
 * missed (same-direction n = 15 and 18, 0.10 % and 0.17 % off) lie in the crowd n >= 10 whose
 * half-power bands (14 Hz) cover lines 0.1-0.3 % apart; where the modes standing for that crowd
 * fall moves with any setting (orders 56-64 and ir_skip 2-8 give 26-30 predicting backward,
 * 28-30 predicting forward), so that count is not asserted. */
static void ring_noise_free_root_finders(void **state)
{
    (void)state;
    char dir[256], args[512], path[600];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(args, sizeof args, "frf -o '%s' --seed 1 --snr-db inf --no-rim", dir);
    if (ring_generate(args)) {
        ring_remove_dir(dir);
        print_message("# EMA_RINGGEN not set: skipped\n");
        skip();
    }
    ring_truth *t = malloc(sizeof *t);
    assert_non_null(t);
    assert_int_equal(ring_truth_read(dir, t), 0);
    snprintf(path, sizeof path, "%s/frf.uff", dir);
    ema_mode_set *ma = ring_modes_by(path, 0), *mz = ring_modes_by(path, 1);
    assert_int_equal(ma->n_modes, mz->n_modes);
    double wf = 0, wz = 0;
    for (size_t k = 0; k < ma->n_modes; k++) {
        wf = fmax(wf, fabs(ma->modes[k].frequency_hz / mz->modes[k].frequency_hz - 1));
        wz = fmax(wz, fabs(ma->modes[k].damping_ratio / mz->modes[k].damping_ratio - 1));
    }
    print_message("# %zu modes; Ehrlich-Aberth against zgeev: %.2g in frequency, %.2g in "
                  "damping\n", ma->n_modes, wf, wz);
    assert_true(wf < 3e-6);
    assert_true(wz < 1e-4);
    for (int c = 0; c < 2; c++) {
        ring_score sc = ring_score_modes(t, c ? mz : ma, 20, 320, 1e-7, 1e-5);
        size_t nl = 0, dist = ring_distinct_found(t, c ? mz : ma, 20, 320, 0.001, 0.001, &nl);
        print_message("# %s: %zu of %zu separated lines within 1e-7 and 1e-5 (worst %.2g, %.2g); "
                      "%zu of %zu distinct lines within 0.1 %%\n", c ? "zgeev" : "Ehrlich-Aberth",
                      sc.found, sc.lines, sc.worst_f, sc.worst_d, dist, nl);
        assert_true(sc.lines >= 11);
        assert_int_equal(sc.found, sc.lines);
    }
    ema_mode_set_free(ma);
    ema_mode_set_free(mz);
    free(t);
    ring_remove_dir(dir);
}

/* The ring test at 60 dB, seeds 1 and 2: at least 17 of the 31 lines more than 0.1 % from every
 * other found within 0.1 %, every separated line in 40-300 Hz within 0.01 % and 0.5 %. Measured:
 * 18 of 31, worst 0.0029 % and 0.07 %; LSCE predicting forward, 15 and 17 of 31, worst 0.010 %
 * and 0.41 % (seeds 1-5: 18-19 against 15-17). */
static void ring_distinct_lines_60db(void **state)
{
    (void)state;
    for (int seed = 1; seed <= 2; seed++) {
        char dir[256], args[512], path[600];
        assert_non_null(ema_test_tmpdir(dir, sizeof dir));
        snprintf(args, sizeof args, "frf -o '%s' --seed %d --snr-db 60 --no-rim", dir, seed);
        if (ring_generate(args)) {
            ring_remove_dir(dir);
            print_message("# EMA_RINGGEN not set: skipped\n");
            skip();
        }
        ring_truth *t = malloc(sizeof *t);
        assert_non_null(t);
        assert_int_equal(ring_truth_read(dir, t), 0);
        snprintf(path, sizeof path, "%s/frf.uff", dir);
        ema_mode_set *ms = ring_modes_by(path, 0);
        size_t nl = 0, dist = ring_distinct_found(t, ms, 20, 320, 0.001, 0.001, &nl);
        ring_score sc = ring_score_modes(t, ms, 40, 300, 1e-4, 5e-3);
        print_message("# seed %d, 60 dB: %zu of %zu distinct lines within 0.1 %%; %zu of %zu "
                      "separated lines within 0.01 %% and 0.5 %% (worst %.2g, %.2g)\n", seed, dist,
                      nl, sc.found, sc.lines, sc.worst_f, sc.worst_d);
        assert_true(nl >= 31);
        assert_true(dist >= 17);
        assert_true(sc.lines >= 10);
        assert_int_equal(sc.found, sc.lines);
        ema_mode_set_free(ms);
        free(t);
        ring_remove_dir(dir);
    }
}

static void indicators_closed_form(void **state)
{
    (void)state;
    double complex rot = cexp(I * 0.7);
    double complex a[3] = {1 * rot, -2 * rot, 0.5 * rot}, b[2] = {1, I};
    double mpc, mpd;
    ema_modal_mpc_mpd(a, 3, &mpc, &mpd);
    assert_close(mpc, 1, 0, 1e-12);
    assert_close(mpd, 0, 0, 1e-9);
    ema_modal_mpc_mpd(b, 2, &mpc, &mpd);
    assert_close(mpc, 0, 0, 1e-12);
    assert_close(mpd, 45, 0, 1e-9);
    double complex c[3] = {1, 2, 3}, e[3] = {3, 2, 1};
    assert_close(ema_modal_mac(a, a, 3), 1, 0, 1e-12);
    assert_close(ema_modal_mac(c, e, 3), 100.0 / 196.0, 1e-12, 0);
}

static void classification_rules(void **state)
{
    (void)state;
    ema_stab_diagram d;
    memset(&d, 0, sizeof d);
    ema_pole p[6];
    double complex v[6 * 2] = {1, 0, 1, 0, 0, 1, 1, 0.01, 1, 0.5, 1, 0};
    struct { int o; double f, z; } in[6] = {{1, 100, 0.01}, {2, 100.5, 0.0102}, {2, 150, 0.02},
                                            {3, 100.6, 0.02}, {3, 150.1, 0.0201}, {3, 180, 0.01}};
    for (int i = 0; i < 6; i++) {
        p[i].order = in[i].o;
        p[i].frequency_hz = in[i].f;
        p[i].damping_ratio = in[i].z;
        p[i].lambda = -in[i].z * 2 * M_PI * in[i].f + I * 2 * M_PI * in[i].f;
    }
    d.poles = p;
    d.n_poles = 6;
    d.vectors = v;
    d.vec_len = 2;
    d.n_orders = 3;
    d.order_max = 3;
    ema_stab_classify(&d, NULL);
    assert_int_equal(p[0].cls, EMA_POLE_NEW);
    assert_int_equal(p[1].cls, EMA_POLE_STABLE);   /* 0.5 %, 2 %, same vector */
    assert_int_equal(p[2].cls, EMA_POLE_NEW);      /* 50 % from 100 Hz */
    assert_int_equal(p[3].cls, EMA_POLE_FREQ);     /* damping doubled */
    assert_int_equal(p[4].cls, EMA_POLE_FREQ_DAMP); /* vector MAC 0.8 */
    assert_int_equal(p[5].cls, EMA_POLE_NEW);
    /* Manual selection prefers the highest class. */
    double f = 100.55;
    double complex lam;
    assert_int_equal(ema_stab_pick(&d, &f, 1, &lam, NULL), EMA_OK);
    assert_close(cimag(lam), 2 * M_PI * 100.5, 1e-12, 0);
    f = 400;
    assert_int_equal(ema_stab_pick(&d, &f, 1, &lam, NULL), EMA_ENODATA);
}

static void bad_settings(void **state)
{
    (void)state;
    test_model m = tm_default();
    ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, 40, 0, 53);
    ema_modal_config cfg = ema_modal_config_default();
    ema_stab_diagram *d = NULL;
    ema_error err;
    cfg.band_hz[0] = 100;
    cfg.band_hz[1] = 101;
    assert_int_equal(ema_lsce_poles(s, &cfg, &d, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "band"));
    cfg.band_hz[1] = 130;
    cfg.order_max = 90;
    assert_int_equal(ema_lsce_poles(s, &cfg, &d, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "order"));
    cfg = ema_modal_config_default();
    cfg.ir_fraction = 1.5;
    assert_int_equal(ema_lsce_poles(s, &cfg, &d, &err), EMA_EINVAL);
    assert_null(d);
    double complex lam = -1 - 5 * I;
    ema_lsfd_result *r = NULL;
    assert_int_equal(ema_lsfd_fit(s, NULL, &lam, 1, 1, &r, &err), EMA_EINVAL);
    ema_frf_set_free(s);
}

static void stab_csv(void **state)
{
    (void)state;
    test_model m = tm_default();
    ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, 40, 0, 59);
    ema_modal_config cfg = ema_modal_config_default();
    cfg.band_hz[0] = 20;
    cfg.band_hz[1] = 330;
    cfg.order_max = 20;
    ema_stab_diagram *d = NULL;
    assert_int_equal(ema_lsce_poles(s, &cfg, &d, NULL), EMA_OK);
    char dir[256], path[512], line[256];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/stab.csv", dir);
    assert_int_equal(ema_stab_write_csv(d, path, NULL), EMA_OK);
    FILE *fp = fopen(path, "r");
    assert_non_null(fp);
    assert_non_null(fgets(line, sizeof line, fp));
    assert_string_equal(line, "order,frequency_hz,damping_ratio,class,mac_prev\n");
    size_t rows = 0;
    while (fgets(line, sizeof line, fp))
        rows++;
    fclose(fp);
    assert_int_equal(rows, d->n_poles);
    remove(path);
    remove(dir);
    ema_stab_diagram_free(d);
    ema_frf_set_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(indicators_closed_form),
        cmocka_unit_test(aberth_roots_are_companion_eigenvalues),
        cmocka_unit_test(classification_rules),
        cmocka_unit_test(snr40_full_band),
        cmocka_unit_test(snr30_and_20),
        cmocka_unit_test(zoom_band_above_zero),
        cmocka_unit_test(wrapped_tail_left_out),
        cmocka_unit_test(high_order_accuracy),
        cmocka_unit_test(normal_equations_pitfall),
        cmocka_unit_test(exp_window_removed),
        cmocka_unit_test(single_reference_receptance),
        cmocka_unit_test(bad_settings),
        cmocka_unit_test(stab_csv),
        cmocka_unit_test(ring_separated_lines),
        cmocka_unit_test(close_pair_default_orders),
        cmocka_unit_test(ring_noise_free_root_finders),
        cmocka_unit_test(ring_distinct_lines_60db),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
