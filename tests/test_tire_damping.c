/* Tests of the damping fit: the strain-energy fractions per wavenumber against references computed
 * other ways (the eigenvalue's energy balance, the derivative of the closed-form eigenvalue, and
 * the assembled finite-difference stiffness split term by term); recovery of known loss factors
 * and Rayleigh coefficients from synthetic tables made with those independent energies, over
 * noise seeds, with the pass rate of their standard errors; the law named for a Rayleigh and a
 * strain-energy truth; the paper's measured table; feeding the fitted law back into the model;
 * bad input. */
#include <complex.h>
#include <lapacke.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <cmocka.h>
#include <jansson.h>

#include "ema.h"
#include "ema_test.h"

/* the stiffness parameter of term j, the test's own map (docs/tire-model.md) */
static double *field_of(ema_tire_params *p, int j)
{
    switch (j) {
    case EMA_TIRE_TERM_EI: return &p->bending_stiffness_n_m2;
    case EMA_TIRE_TERM_T: return &p->tension_n;
    case EMA_TIRE_TERM_K1: return &p->k1_n_per_m2;
    case EMA_TIRE_TERM_K2: return &p->k2_n_per_m2;
    case EMA_TIRE_TERM_GS: return &p->sidewall_shear_n;
    case EMA_TIRE_TERM_KHUB: return &p->hub_stiffness_n_per_m;
    case EMA_TIRE_TERM_KGA: return &p->tread_shear_stiffness_n;
    case EMA_TIRE_TERM_KT: return &p->tangential_stiffness_n_per_m2;
    case EMA_TIRE_TERM_EA: return &p->membrane_stiffness_n;
    default: return NULL;
    }
}

/* ---- reference: the assembled FD model, its stiffness split term by term ---- */

typedef struct {
    size_t nd;
    double *lam;   /* eigenvalues, ascending, rad^2/s^2 */
    double *u;     /* u[r * EMA_TIRE_TERM_COUNT + j]: phi_r^T K_j phi_r, phi_r^T M phi_r = 1 */
} dense_energy;

static void dense_energy_free(dense_energy *d)
{
    free(d->lam);
    free(d->u);
}

/* K_j = K(p with k_j doubled) - K(p) (the assembly is linear in each stiffness) */
static void dense_energies(const ema_tire_params *p, int N, dense_energy *d)
{
    size_t nd = ema_tire_effect_n_dof(p, N);
    double *K = calloc(nd * nd, sizeof *K), *Kj = calloc(nd * nd, sizeof *Kj);
    double *m = calloc(nd, sizeof *m), *mj = calloc(nd, sizeof *mj);
    double *phi = calloc(nd * nd, sizeof *phi), *t = calloc(nd, sizeof *t);
    d->nd = nd;
    d->lam = calloc(nd, sizeof *d->lam);
    d->u = calloc(nd * EMA_TIRE_TERM_COUNT, sizeof *d->u);
    assert_non_null(K), assert_non_null(Kj), assert_non_null(phi), assert_non_null(d->u);
    assert_int_equal(ema_tire_effect_assemble(p, N, K, nd, m, NULL), EMA_OK);
    for (size_t j = 0; j < nd; j++)
        for (size_t i = 0; i < nd; i++)
            phi[i + j * nd] = K[i + j * nd] / sqrt(m[i] * m[j]);
    assert_int_equal(LAPACKE_dsyev(LAPACK_COL_MAJOR, 'V', 'U', (lapack_int)nd, phi,
                                   (lapack_int)nd, d->lam), 0);
    for (size_t r = 0; r < nd; r++)
        for (size_t i = 0; i < nd; i++)
            phi[i + r * nd] /= sqrt(m[i]);
    unsigned terms = ema_tire_energy_terms(p);
    for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++) {
        if (!((terms >> j) & 1u))
            continue;
        ema_tire_params q = *p;
        *field_of(&q, j) *= 2.0;
        assert_int_equal(ema_tire_effect_assemble(&q, N, Kj, nd, mj, NULL), EMA_OK);
        for (size_t k = 0; k < nd * nd; k++)
            Kj[k] -= K[k];
        for (size_t r = 0; r < nd; r++) {
            double s = 0.0;
            for (size_t c = 0; c < nd; c++) {
                double a = 0.0;
                for (size_t i = 0; i < nd; i++)
                    a += Kj[i + c * nd] * phi[i + r * nd];
                s += a * phi[c + r * nd];
            }
            d->u[r * EMA_TIRE_TERM_COUNT + j] = s;
        }
    }
    free(K), free(Kj), free(m), free(mj), free(phi), free(t);
}

/* the dense eigenpair with eigenvalue l (relative 1e-8), its fractions; -1 if none */
static long dense_match(const dense_energy *d, double l, double frac[EMA_TIRE_TERM_COUNT])
{
    long best = -1;
    for (size_t r = 0; r < d->nd; r++)
        if (fabs(d->lam[r] - l) <= 1e-8 * l && (best < 0 || fabs(d->lam[r] - l) <
                                                               fabs(d->lam[best] - l)))
            best = (long)r;
    if (best < 0)
        return -1;
    double s = 0.0;
    for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++)
        s += d->u[best * EMA_TIRE_TERM_COUNT + j];
    for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++)
        frac[j] = d->u[best * EMA_TIRE_TERM_COUNT + j] / s;
    return best;
}

/* parameters away from the defaults (other masses and stiffnesses) */
static void p_moved(ema_tire_params *p, ema_tire_effect e)
{
    ema_tire_params_default(p);
    p->effect = e;
    p->bending_stiffness_n_m2 *= 1.37;
    p->tension_n *= 0.91;
    p->k1_n_per_m2 *= 1.23;
    p->k2_n_per_m2 *= 0.84;
    p->sidewall_mass_kg_per_m *= 1.45;
    p->tread_mass_kg_per_m *= 0.93;
    p->sidewall_shear_n = 3.1e4;
    p->tread_shear_stiffness_n = 3.3e4;
    p->tangential_stiffness_n_per_m2 = 1.7e6;
    p->hub_stiffness_n_per_m = 4.1e7;
}

/* ---- energies ---- */

/* closed form: the terms add up to omega^2 (from the shape) and omega^2 and V/W are those of the
 * model's own closed form (ema_tire_continuous, ema_tire_fd_harmonic, ema_tire_effect_harmonic) */
static void test_energy_balance(void **state)
{
    (void)state;
    for (int e = 0; e < 2; e++) {
        ema_tire_params p;
        p_moved(&p, e ? EMA_TIRE_EFFECT_SIDEWALL_SHEAR : EMA_TIRE_EFFECT_NONE);
        for (int N = 0; N <= 60; N += 60)
            for (int n = 0; n <= 25; n++)
                for (int f = 0; f < 2; f++) {
                    ema_tire_mode_energy en;
                    assert_int_equal(ema_tire_mode_energy_compute(&p, N, f, n,
                                                                  EMA_TIRE_ENERGY_CLOSED_FORM,
                                                                  &en, NULL), EMA_OK);
                    double s = 0.0, fs = 0.0;
                    for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++)
                        s += en.term[j], fs += en.fraction[j];
                    assert_close(s, en.omega2, 1e-10, 0);
                    assert_close(fs, 1.0, 1e-12, 0);
                    double fc[2], fsn[2], fr[2], rr[2];
                    assert_int_equal(ema_tire_effect_harmonic(&p, N, n, fc, fsn, NULL), EMA_OK);
                    double w = 2.0 * M_PI * fc[f];
                    assert_close(en.omega2, w * w, 1e-10, 0);
                    if (e == 0) {
                        if (N == 0)
                            assert_int_equal(ema_tire_continuous(&p, n, fr, rr, NULL), EMA_OK);
                        else
                            assert_int_equal(ema_tire_fd_harmonic(&p, N, n, fr, rr, NULL), EMA_OK);
                        assert_close(en.ratio, rr[f], 1e-8, 1e-12);
                        assert_close(en.term[EMA_TIRE_TERM_GS], 0.0, 0, 0);
                    }
                }
    }
}

/* U_j / U = d ln(omega^2) / d ln(k_j) of the closed-form eigenvalue of tire.c (baseline) and of
 * the per-harmonic solver (shear), differentiated here */
static void test_energy_derivative(void **state)
{
    (void)state;
    for (int e = 0; e < 2; e++) {
        ema_tire_params p;
        p_moved(&p, e ? EMA_TIRE_EFFECT_SIDEWALL_SHEAR : EMA_TIRE_EFFECT_NONE);
        unsigned terms = ema_tire_energy_terms(&p);
        for (int n = 0; n <= 16; n++)
            for (int f = 0; f < 2; f++) {
                ema_tire_mode_energy en;
                assert_int_equal(ema_tire_mode_energy_compute(&p, 0, f, n,
                                                              EMA_TIRE_ENERGY_CLOSED_FORM, &en,
                                                              NULL), EMA_OK);
                for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++) {
                    if (!((terms >> j) & 1u)) {
                        assert_true(en.fraction[j] == 0.0);
                        continue;
                    }
                    double l[2];
                    for (int s = 0; s < 2; s++) {
                        ema_tire_params q = p;
                        *field_of(&q, j) *= s ? 1.0 - 1e-5 : 1.0 + 1e-5;
                        double fr[2], fc[2], fsn[2];
                        if (e == 0) {
                            assert_int_equal(ema_tire_continuous(&q, n, fr, NULL, NULL), EMA_OK);
                        } else {
                            assert_int_equal(ema_tire_effect_harmonic(&q, 0, n, fc, fsn, NULL),
                                             EMA_OK);
                            fr[f] = fc[f];
                        }
                        l[s] = log(fr[f] * fr[f]);
                    }
                    assert_close(en.fraction[j], (l[0] - l[1]) / 2e-5, 1e-6, 1e-9);
                }
            }
    }
}

/* every symmetric model: the fractions (closed form and sensitivity, FD symbols of N segments)
 * are those of the assembled FD stiffness split term by term, at the dense eigenvalue */
static void test_energy_dense(void **state)
{
    (void)state;
    const int N = 24;
    const ema_tire_effect eff[] = {EMA_TIRE_EFFECT_NONE, EMA_TIRE_EFFECT_SIDEWALL_SHEAR,
                                   EMA_TIRE_EFFECT_SIDEWALL_DISTRIBUTED_MASS,
                                   EMA_TIRE_EFFECT_RIM_FLEXIBILITY,
                                   EMA_TIRE_EFFECT_TREAD_ROTARY_INERTIA,
                                   EMA_TIRE_EFFECT_TANGENTIAL};
    for (size_t e = 0; e < sizeof eff / sizeof eff[0]; e++) {
        ema_tire_params p;
        p_moved(&p, eff[e]);
        dense_energy d;
        dense_energies(&p, N, &d);
        int matched = 0;
        for (int n = 0; n <= 8; n++)
            for (int f = 0; f < 2; f++) {
                for (int meth = 0; meth < 2; meth++) {
                    ema_tire_energy_method mt = meth ? EMA_TIRE_ENERGY_SENSITIVITY
                                                     : EMA_TIRE_ENERGY_AUTO;
                    ema_tire_mode_energy en;
                    assert_int_equal(ema_tire_mode_energy_compute(&p, N, f, n, mt, &en, NULL),
                                     EMA_OK);
                    double fr[EMA_TIRE_TERM_COUNT];
                    long r = dense_match(&d, en.omega2, fr);
                    if (r < 0) {
                        print_error("%s, family %d, n = %d: omega^2 %.12g not a dense "
                                    "eigenvalue\n", ema_tire_effect_name(p.effect), f, n,
                                    en.omega2);
                        fail();
                    }
                    for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++)
                        assert_close(en.fraction[j], fr[j], 0, meth ? 1e-6 : 1e-8);
                    matched++;
                }
            }
        assert_int_equal(matched, 9 * 2 * 2);
        dense_energy_free(&d);
    }
}

/* ---- synthetic tables ---- */

/* same-direction n = 1..8 and opposite-direction n = 1..10 of the FD model of N segments, with
 * frequencies and energy fractions from the dense reference */
typedef struct {
    ema_tire_measured *meas;
    double frac[18][EMA_TIRE_TERM_COUNT];
} table;

static void make_table(const ema_tire_params *p, int N, table *t)
{
    dense_energy d;
    dense_energies(p, N, &d);
    assert_int_equal(ema_tire_measured_alloc(&t->meas, 18, NULL), EMA_OK);
    for (int i = 0; i < 18; i++) {
        int f = i < 8 ? EMA_TIRE_FAMILY_SAME : EMA_TIRE_FAMILY_OPPOSITE, n = i < 8 ? i + 1 : i - 7;
        double fr[2], rr[2];
        assert_int_equal(ema_tire_fd_harmonic(p, N, n, fr, rr, NULL), EMA_OK);
        double w = 2.0 * M_PI * fr[f];
        if (p->effect != EMA_TIRE_EFFECT_NONE) {
            double fc[2], fsn[2];
            assert_int_equal(ema_tire_effect_harmonic(p, N, n, fc, fsn, NULL), EMA_OK);
            w = 2.0 * M_PI * fc[f];
        }
        assert_true(dense_match(&d, w * w, t->frac[i]) >= 0);
        ema_tire_measured_mode *m = &t->meas->modes[i];
        m->order = i + 1;
        m->family = (ema_tire_family)f;
        m->n = n;
        m->frequency_hz = w / (2.0 * M_PI);
    }
    dense_energy_free(&d);
}

/* loss factors of the truth: EI, T, k1, k2, G_s */
static const double eta_true[EMA_TIRE_TERM_COUNT] = {0.31, 0.047, 0.042, 0.061, 0.13};

static int law_index(const ema_tire_damping_result *r, ema_tire_damping_law law)
{
    for (size_t k = 0; k < r->n_candidates; k++)
        if (r->cand[k].law == law)
            return (int)k;
    return -1;
}

/* known loss factors, 0.05 points of noise, 20 seeds: each loss factor within 2 standard errors
 * in at least 85 % of the cases and within 1 in 50..90 % (the errors are calibrated), the
 * strain-energy law named every time */
static void test_recover_loss_factors(void **state)
{
    (void)state;
    const int N = 48, seeds = 20;
    ema_tire_params p;
    p_moved(&p, EMA_TIRE_EFFECT_SIDEWALL_SHEAR);
    table t;
    make_table(&p, N, &t);
    ema_tire_damping_config cfg;
    ema_tire_damping_config_default(&cfg);
    cfg.n_segments = N;
    int in1 = 0, in2 = 0, total = 0, named = 0;
    double worst_rms = 0.0;
    uint64_t rng = 0x9e3779b97f4a7c15ULL;
    for (int s = 0; s < seeds; s++) {
        for (int i = 0; i < 18; i++) {
            double z = 0.0;
            for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++)
                z += 0.5 * eta_true[j] * t.frac[i][j];
            t.meas->modes[i].damping_ratio = z + 0.0005 * ema_test_randn(&rng);
        }
        ema_tire_damping_result *r;
        assert_int_equal(ema_tire_damping_fit(t.meas, &p, &cfg, &r, NULL), EMA_OK);
        int k = law_index(r, EMA_TIRE_LAW_MSE);
        const ema_tire_damping_candidate *c = &r->cand[k];
        assert_true(c->ok);
        assert_int_equal(c->n_params, 5);
        named += r->best == k;
        worst_rms = fmax(worst_rms, c->rms_error_pts);
        for (int q = 0; q < c->n_params; q++) {
            double want = eta_true[c->term[q]];
            double dev = fabs(c->value[q] - want) / c->std_error[q];
            in1 += !c->at_bound[q] && dev <= 1.0;
            in2 += !c->at_bound[q] && dev <= 2.0;
            total++;
        }
        ema_tire_damping_result_free(r);
    }
    print_message("# loss factors within 1 / 2 standard errors: %d / %d of %d; strain energy "
                  "named %d / %d; worst RMS %.3f points\n", in1, in2, total, named, seeds,
                  worst_rms);
    assert_true(in2 >= (int)(0.85 * total));
    assert_true(in1 >= (int)(0.50 * total) && in1 <= (int)(0.90 * total));
    assert_int_equal(named, seeds);
    assert_true(worst_rms < 0.07);
    ema_tire_measured_free(t.meas);
}

/* a Rayleigh truth (coefficients not the defaults) through the same noise: rayleigh named (or a
 * law with fewer parameters, never more), alpha and beta within 2 standard errors */
static void test_rayleigh_truth(void **state)
{
    (void)state;
    const int N = 48, seeds = 20;
    const double alpha = 7.3, beta = 4.4e-5;
    ema_tire_params p;
    p_moved(&p, EMA_TIRE_EFFECT_SIDEWALL_SHEAR);
    table t;
    make_table(&p, N, &t);
    ema_tire_damping_config cfg;
    ema_tire_damping_config_default(&cfg);
    cfg.n_segments = N;
    int named = 0, in2 = 0, total = 0, bigger = 0;
    uint64_t rng = 0x2545f4914f6cdd1dULL;
    for (int s = 0; s < seeds; s++) {
        for (int i = 0; i < 18; i++) {
            double w = 2.0 * M_PI * t.meas->modes[i].frequency_hz;
            t.meas->modes[i].damping_ratio = alpha / (2 * w) + beta * w / 2 +
                                             0.0005 * ema_test_randn(&rng);
        }
        ema_tire_damping_result *r;
        assert_int_equal(ema_tire_damping_fit(t.meas, &p, &cfg, &r, NULL), EMA_OK);
        int k = law_index(r, EMA_TIRE_LAW_RAYLEIGH);
        named += r->best == k;
        bigger += r->cand[r->best].n_params > 2;
        const ema_tire_damping_candidate *c = &r->cand[k];
        const double want[2] = {alpha, beta};
        for (int q = 0; q < 2; q++) {
            in2 += !c->at_bound[q] && fabs(c->value[q] - want[q]) <= 2 * c->std_error[q];
            total++;
        }
        ema_tire_damping_result_free(r);
    }
    print_message("# Rayleigh truth: rayleigh named %d / %d, a larger law %d; alpha, beta within "
                  "2 standard errors %d / %d\n", named, seeds, bigger, in2, total);
    assert_true(named >= seeds - 2);
    assert_true(bigger <= 1);
    assert_true(in2 >= (int)(0.85 * total));
    ema_tire_measured_free(t.meas);
}

/* ---- the paper's table ---- */

static ema_tire_measured *paper_table(void)
{
    char path[1024];
    ema_tire_measured *m;
    assert_int_equal(ema_tire_measured_read(ema_test_data(path, sizeof path,
                                                          "tire/gl073a-measured-modes.csv"),
                                            &m, NULL), EMA_OK);
    assert_int_equal(m->n_modes, 18);
    return m;
}

/* frequencies of the sidewall-shear-coupling model with m_s free (the test's own identification:
 * Levenberg-Marquardt on log-parameters through the public per-harmonic solver) */
typedef struct {
    const ema_tire_measured *m;
    ema_tire_params p;
} freq_ctx;

static void freq_set(freq_ctx *c, const double *x)
{
    c->p.bending_stiffness_n_m2 = exp(x[0]);
    c->p.tension_n = exp(x[1]);
    c->p.k1_n_per_m2 = exp(x[2]);
    c->p.k2_n_per_m2 = exp(x[3]);
    c->p.sidewall_shear_n = exp(x[4]);
    c->p.sidewall_mass_kg_per_m = exp(x[5]);
}

static int freq_residual(const double *x, double *r, void *vc)
{
    freq_ctx *c = vc;
    freq_set(c, x);
    for (size_t i = 0; i < c->m->n_modes; i++) {
        double fc[2], fs[2];
        if (ema_tire_effect_harmonic(&c->p, 0, c->m->modes[i].n, fc, fs, NULL))
            return -1;
        r[i] = fc[c->m->modes[i].family] / c->m->modes[i].frequency_hz - 1.0;
    }
    return 0;
}

/* Rayleigh: the least-squares fit the defaults of docs/tire-model.md were made with
 * (alpha = 11.54 1/s, beta = 3.347e-5 s) and its 0.59 points RMS; the strain-energy law with the
 * energies of the shear-coupling model with m_s free (0.37 % frequency RMS, EI = 34 N m^2 by an
 * independent fit) named, at most 0.15 points RMS */
static void test_paper_table(void **state)
{
    (void)state;
    ema_tire_measured *m = paper_table();
    freq_ctx fc;
    fc.m = m;
    ema_tire_params_default(&fc.p);
    fc.p.effect = EMA_TIRE_EFFECT_SIDEWALL_SHEAR;
    double x[6] = {log(30.0), log(1.6e5), log(8e6), log(4e6), log(4e4), log(12.0)};
    ema_tire_fit_lm_config lm = ema_tire_fit_lm_config_default();
    ema_tire_fit_lm_result lr;
    ema_status st = ema_tire_fit_lm(freq_residual, &fc, 6, 18, x, &lm, &lr, NULL);
    assert_true(st == EMA_OK || st == EMA_ESINGULAR);
    freq_set(&fc, x);
    double f_rms = 100 * sqrt(lr.rss / 18);
    print_message("# frequency model: RMS %.3f %%, EI %.1f N m^2, m_s %.2f kg/m, G_s %.3g N\n",
                  f_rms, fc.p.bending_stiffness_n_m2, fc.p.sidewall_mass_kg_per_m,
                  fc.p.sidewall_shear_n);
    assert_true(f_rms < 0.38);
    assert_true(fc.p.bending_stiffness_n_m2 > 30 && fc.p.bending_stiffness_n_m2 < 40);

    ema_tire_damping_config cfg;
    ema_tire_damping_config_default(&cfg);
    ema_tire_damping_result *r;
    assert_int_equal(ema_tire_damping_fit(m, &fc.p, &cfg, &r, NULL), EMA_OK);
    for (size_t k = 0; k < r->n_candidates; k++) {
        const ema_tire_damping_candidate *c = &r->cand[k];
        print_message("# %-20s k = %d RMS %.3f max %.3f AICc %.1f CV %.3f points:",
                      ema_tire_damping_law_name(c->law), c->n_params, c->rms_error_pts,
                      c->max_error_pts, c->aicc, c->cv_rms_error_pts);
        for (int j = 0; j < c->n_params; j++)
            print_message(" %s = %.4g +- %.2g%s", c->param_name[j], c->value[j],
                          c->std_error[j], c->at_bound[j] ? " (bound)" : "");
        print_message("\n");
    }
    const ema_tire_damping_candidate *ray = &r->cand[law_index(r, EMA_TIRE_LAW_RAYLEIGH)];
    assert_close(ray->value[0], 11.54, 0, 0.005);
    assert_close(ray->value[1], 3.347e-5, 0, 0.0005e-5);
    assert_close(ray->rms_error_pts, 0.59, 0, 0.005);
    int k = law_index(r, EMA_TIRE_LAW_MSE);
    assert_int_equal(r->best, k);
    assert_true(r->cand[k].rms_error_pts <= 0.15);
    assert_int_equal(r->cand[k].n_params, 5);
    for (size_t j = 0; j < r->n_candidates; j++)
        if ((int)j != k)
            assert_true(r->cand[j].rms_error_pts > 0.55);
    assert_non_null(strstr(r->evidence, "same-direction n = 8 mode (165.8 Hz, 3.76 %)"));
    assert_non_null(strstr(r->evidence, "opposite-direction n = 1 mode (179.1 Hz, 2.13 %)"));
    ema_tire_damping_result_free(r);
    ema_tire_measured_free(m);
}

/* through the diagnosis: the damping result is the fit with the energies of the model named, and
 * ema-diagnosis-1 carries it with the keys of docs/formats.md */
static void test_diagnosis(void **state)
{
    (void)state;
    ema_tire_measured *m = paper_table();
    ema_diagnose_config cfg;
    ema_diagnose_config_default(&cfg);
    cfg.effects = 1u << EMA_TIRE_EFFECT_SIDEWALL_SHEAR;
    ema_diagnose_result *d;
    assert_int_equal(ema_diagnose_run(m, NULL, &cfg, &d, NULL), EMA_OK);
    assert_non_null(d->damping);
    const ema_tire_params *named = &d->cand[d->best].params;
    assert_int_equal(d->damping->model.effect, named->effect);
    ema_tire_damping_config dc;
    ema_tire_damping_config_default(&dc);
    ema_tire_damping_result *r;
    assert_int_equal(ema_tire_damping_fit(m, named, &dc, &r, NULL), EMA_OK);
    assert_int_equal(d->damping->best, r->best);
    for (size_t k = 0; k < r->n_candidates; k++)
        assert_close(d->damping->cand[k].rms_error_pts, r->cand[k].rms_error_pts, 1e-12, 0);
    const ema_tire_damping_candidate *best = &r->cand[r->best],
                                     *ray = &r->cand[law_index(r, EMA_TIRE_LAW_RAYLEIGH)];
    print_message("# diagnosis (model %s): damping best %s, %.3f points RMS (rayleigh %.3f)\n",
                  ema_tire_effect_name(named->effect), ema_tire_damping_law_name(best->law),
                  best->rms_error_pts, ray->rms_error_pts);
    assert_int_equal(best->law, EMA_TIRE_LAW_MSE);
    assert_true(best->rms_error_pts < ray->rms_error_pts);

    char dir[256], path[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/d.json", dir);
    assert_int_equal(ema_diagnose_write_json(path, d, NULL), EMA_OK);
    json_error_t je;
    json_t *root = json_load_file(path, 0, &je);
    assert_non_null(root);
    json_t *jd = json_object_get(root, "damping");
    assert_true(json_is_object(jd));
    assert_string_equal(json_string_value(json_object_get(jd, "best")), "modal-strain-energy");
    json_t *cands = json_object_get(jd, "candidates");
    assert_int_equal(json_array_size(cands), r->n_candidates);
    int seen_rayleigh = 0;
    for (size_t k = 0; k < json_array_size(cands); k++) {
        json_t *c = json_array_get(cands, k);
        const char *nm = json_string_value(json_object_get(c, "name"));
        assert_non_null(nm);
        seen_rayleigh |= strcmp(nm, "rayleigh") == 0;
        assert_true(json_is_integer(json_object_get(c, "n_params")));
        assert_close(json_real_value(json_object_get(c, "rms_error_pts")),
                     r->cand[k].rms_error_pts, 1e-12, 0);
        assert_true(json_is_real(json_object_get(c, "max_error_pts")));
        assert_true(json_is_real(json_object_get(c, "aicc")));
        json_t *pp = json_object_get(c, "params");
        assert_int_equal(json_object_size(pp), (size_t)r->cand[k].n_params);
        for (int j = 0; j < r->cand[k].n_params; j++) {
            json_t *v = json_object_get(pp, r->cand[k].param_name[j]);
            assert_true(json_is_object(v));
            assert_close(json_real_value(json_object_get(v, "value")), r->cand[k].value[j],
                         1e-12, 0);
            assert_true(json_is_boolean(json_object_get(v, "at_bound")));
            assert_non_null(json_object_get(v, "std_error"));
        }
    }
    assert_true(seen_rayleigh);
    assert_int_equal(json_array_size(json_object_get(jd, "modes")), 18);
    json_decref(root);
    snprintf(path, sizeof path, "%s/d.md", dir);
    assert_int_equal(ema_diagnose_write_md(path, d, NULL), EMA_OK);
    FILE *fp = fopen(path, "r");
    char line[4096];
    int sec = 0, row = 0;
    while (fp && fgets(line, sizeof line, fp)) {
        sec |= strcmp(line, "## Damping\n") == 0;
        row |= sec && strncmp(line, "| modal-strain-energy | ", 24) == 0;
    }
    if (fp)
        fclose(fp);
    assert_true(sec && row);
    remove(path);
    snprintf(path, sizeof path, "%s/d.json", dir);
    remove(path);
    rmdir(dir);
    ema_tire_damping_result_free(r);
    ema_diagnose_result_free(d);
    ema_tire_measured_free(m);
}

/* the fitted law as the damping model of ema-tire-1: the model's modes get the ratios the fit
 * predicts at the measured modes (strain energy: the modal table; rayleigh: alpha and beta) */
static void test_apply(void **state)
{
    (void)state;
    ema_tire_measured *m = paper_table();
    ema_tire_params p;
    ema_tire_params_default(&p);
    p.effect = EMA_TIRE_EFFECT_SIDEWALL_SHEAR;
    p.sidewall_shear_n = 2.5e4;
    ema_tire_damping_config cfg;
    ema_tire_damping_config_default(&cfg);
    ema_tire_damping_result *r;
    assert_int_equal(ema_tire_damping_fit(m, &p, &cfg, &r, NULL), EMA_OK);
    for (int law = 0; law < EMA_TIRE_LAW_COUNT; law++) {
        int k = law_index(r, (ema_tire_damping_law)law);
        ema_tire_params q = p;
        assert_int_equal(ema_tire_damping_apply(r, k, &q, NULL), EMA_OK);
        assert_int_equal(q.damping, law == EMA_TIRE_LAW_RAYLEIGH ? EMA_TIRE_DAMPING_RAYLEIGH
                                                                 : EMA_TIRE_DAMPING_MODAL);
        char dir[256], path[512];
        assert_non_null(ema_test_tmpdir(dir, sizeof dir));
        snprintf(path, sizeof path, "%s/p.json", dir);
        assert_int_equal(ema_tire_params_write(path, &q, NULL), EMA_OK);
        ema_tire_params back;
        assert_int_equal(ema_tire_params_read(path, &back, NULL), EMA_OK);
        remove(path);
        rmdir(dir);
        ema_mode_set *ms;
        assert_int_equal(ema_tire_modes(&back, 120, EMA_TIRE_SOLVER_CONTINUOUS, 10, &ms, NULL),
                         EMA_OK);
        int checked = 0;
        for (size_t i = 0; i < r->n_modes; i++) {
            const ema_tire_measured_mode *mm = &r->modes[i];
            for (size_t j = 0; j < ms->n_modes; j++) {
                const ema_mode *md = &ms->modes[j];
                if (md->n != mm->n || strcmp(md->family, ema_tire_family_name(mm->family)))
                    continue;
                /* proportional laws: at the model's frequency, not the measured one */
                double want = r->cand[k].predicted[i];
                if (law == EMA_TIRE_LAW_RAYLEIGH || law == EMA_TIRE_LAW_CAUGHEY) {
                    double w = 2 * M_PI * md->frequency_hz;
                    const double *v = r->cand[k].value;
                    want = v[0] / (2 * w) + v[1] * w / 2 +
                           (law == EMA_TIRE_LAW_CAUGHEY ? v[2] * w * w * w / 2 : 0.0);
                }
                assert_close(md->damping_ratio, want, 1e-9, 1e-12);
                checked++;
                break;
            }
        }
        assert_int_equal(checked, 18);
        ema_mode_set_free(ms);
    }
    ema_tire_damping_result_free(r);
    ema_tire_measured_free(m);
}

/* ---- bad input ---- */

static void test_bad_input(void **state)
{
    (void)state;
    ema_tire_params p;
    ema_tire_params_default(&p);
    ema_tire_mode_energy en;
    ema_error err;
    assert_int_equal(ema_tire_mode_energy_compute(&p, 0, 2, 1, EMA_TIRE_ENERGY_AUTO, &en, &err),
                     EMA_EINVAL);
    assert_int_equal(ema_tire_mode_energy_compute(&p, 0, 0, -1, EMA_TIRE_ENERGY_AUTO, &en, &err),
                     EMA_EINVAL);
    assert_int_equal(ema_tire_mode_energy_compute(&p, 20, 0, 11, EMA_TIRE_ENERGY_AUTO, &en, &err),
                     EMA_EINVAL);
    assert_non_null(strstr(ema_error_detail(&err), "n = 11"));
    ema_tire_params q = p;
    q.effect = EMA_TIRE_EFFECT_TREAD_ROTARY_INERTIA;
    assert_int_equal(ema_tire_mode_energy_compute(&q, 0, 0, 3, EMA_TIRE_ENERGY_CLOSED_FORM, &en,
                                                  &err), EMA_EINVAL);
    q = p;
    q.k1_n_per_m2 = -1;
    assert_int_equal(ema_tire_mode_energy_compute(&q, 0, 0, 3, EMA_TIRE_ENERGY_AUTO, &en, &err),
                     EMA_EINVAL);
    assert_non_null(strstr(ema_error_detail(&err), "k1_n_per_m2"));

    ema_tire_measured *m = paper_table();
    ema_tire_damping_config cfg;
    ema_tire_damping_config_default(&cfg);
    ema_tire_damping_result *r = (void *)1;
    ema_tire_damping_config bad = cfg;
    bad.laws = 0;
    assert_int_equal(ema_tire_damping_fit(m, &p, &bad, &r, &err), EMA_EINVAL);
    assert_null(r);
    bad = cfg;
    bad.aicc_margin = NAN;
    assert_int_equal(ema_tire_damping_fit(m, &p, &bad, &r, &err), EMA_EINVAL);
    bad = cfg;
    bad.n_segments = 2;
    assert_int_equal(ema_tire_damping_fit(m, &p, &bad, &r, &err), EMA_EINVAL);
    /* modes without a damping ratio (NaN) or out of [0, 1) are skipped; fewer than 3: ENODATA */
    for (size_t i = 2; i < m->n_modes; i++)
        m->modes[i].damping_ratio = i % 2 ? NAN : 1.5;
    assert_int_equal(ema_tire_damping_fit(m, &p, &cfg, &r, &err), EMA_ENODATA);
    assert_non_null(strstr(ema_error_detail(&err), "2 modes"));
    m->modes[4].damping_ratio = 0.02;
    assert_int_equal(ema_tire_damping_fit(m, &p, &cfg, &r, &err), EMA_OK);
    assert_int_equal(r->n_modes, 3);
    /* 3 modes fit only the laws with at most one parameter (m >= k + 2) */
    for (size_t k = 0; k < r->n_candidates; k++)
        assert_int_equal(r->cand[k].ok, r->cand[k].n_params <= 1);
    assert_int_equal(ema_tire_damping_apply(r, law_index(r, EMA_TIRE_LAW_RAYLEIGH), &p, &err),
                     EMA_EINVAL);
    assert_true(isnan(ema_tire_damping_predict(r, 7, 0, 1)));
    ema_tire_damping_result_free(r);
    ema_tire_damping_result_free(NULL);
    ema_tire_measured_free(m);
    assert_string_equal(ema_tire_damping_law_name(EMA_TIRE_LAW_RAYLEIGH), "rayleigh");
    assert_string_equal(ema_tire_damping_law_name(EMA_TIRE_LAW_MSE), "modal-strain-energy");
    assert_string_equal(ema_tire_damping_law_name(99), "?");
    assert_string_equal(ema_tire_energy_term_name(EMA_TIRE_TERM_GS), "G_s");
    assert_string_equal(ema_tire_energy_term_name(-1), "?");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_energy_balance),
        cmocka_unit_test(test_energy_derivative),
        cmocka_unit_test(test_energy_dense),
        cmocka_unit_test(test_recover_loss_factors),
        cmocka_unit_test(test_rayleigh_truth),
        cmocka_unit_test(test_paper_table),
        cmocka_unit_test(test_diagnosis),
        cmocka_unit_test(test_apply),
        cmocka_unit_test(test_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
