/* Tests of the tire model identification: the optimisers on problems with known answers, the
 * recovery of known parameters from the model's own modes, the coverage of the standard errors,
 * the measured GL073A table, the classification of synthetic shapes and bad input. */
#include <complex.h>
#include <string.h>

#include <jansson.h>

#include "ema_test.h"
#include "ema/tire_fit.h"

/* ---- generic optimisers on problems with known answers ---- */

static double shifted_bowl(const double *x, void *ctx)
{
    (void)ctx;
    static const double c[3] = {0.37, -1.21, 2.385};
    double s = 0.0;
    for (int j = 0; j < 3; j++)
        s += (double)(j + 1) * (x[j] - c[j]) * (x[j] - c[j]);
    return s;
}

static double rosenbrock(const double *x, void *ctx)
{
    (void)ctx;
    return 100.0 * (x[1] - x[0] * x[0]) * (x[1] - x[0] * x[0]) + (1.0 - x[0]) * (1.0 - x[0]);
}

static double nowhere(const double *x, void *ctx)
{
    (void)x, (void)ctx;
    return NAN;
}

static void test_ga_known_minima(void **state)
{
    (void)state;
    ema_tire_fit_ga_config cfg = ema_tire_fit_ga_config_default();
    double lo[3] = {-5, -5, -5}, hi[3] = {5, 5, 5}, x[3], f;
    double hb[301], hm[301];
    assert_int_equal(ema_tire_fit_ga(shifted_bowl, NULL, 3, lo, hi, &cfg, x, &f, hb, hm, NULL),
                     EMA_OK);
    assert_close(x[0], 0.37, 0, 1e-3);
    assert_close(x[1], -1.21, 0, 1e-3);
    assert_close(x[2], 2.385, 0, 1e-3);
    assert_true(f < 1e-5);
    for (int g = 1; g <= 300; g++) {
        assert_true(hb[g] <= hb[g - 1]); /* elitist: the best never gets worse */
        assert_true(hm[g] >= hb[g]);
    }
    assert_close(hb[300], f, 0, 0);
    /* Rosenbrock's curved valley, minimum (1, 1) */
    double lo2[2] = {-2, -2}, hi2[2] = {2, 2}, x2[2];
    assert_int_equal(ema_tire_fit_ga(rosenbrock, NULL, 2, lo2, hi2, &cfg, x2, &f, NULL, NULL,
                                     NULL), EMA_OK);
    assert_close(x2[0], 1.0, 0, 0.02);
    assert_close(x2[1], 1.0, 0, 0.04);
    /* same seed, same run bit for bit; another seed, another run */
    double y[3], z[3];
    assert_int_equal(ema_tire_fit_ga(shifted_bowl, NULL, 3, lo, hi, &cfg, y, NULL, NULL, NULL,
                                     NULL), EMA_OK);
    assert_memory_equal(x, y, sizeof x);
    cfg.seed = 2;
    assert_int_equal(ema_tire_fit_ga(shifted_bowl, NULL, 3, lo, hi, &cfg, z, NULL, NULL, NULL,
                                     NULL), EMA_OK);
    assert_true(memcmp(x, z, sizeof x) != 0);
    /* bad configurations and an objective that never evaluates */
    ema_error err;
    cfg = ema_tire_fit_ga_config_default();
    cfg.population = 2;
    assert_int_equal(ema_tire_fit_ga(shifted_bowl, NULL, 3, lo, hi, &cfg, x, NULL, NULL, NULL,
                                     &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "population"));
    cfg = ema_tire_fit_ga_config_default();
    double badhi[3] = {5, -5, 5};
    assert_int_equal(ema_tire_fit_ga(shifted_bowl, NULL, 3, lo, badhi, &cfg, x, NULL, NULL, NULL,
                                     &err), EMA_EINVAL);
    assert_int_equal(ema_tire_fit_ga(nowhere, NULL, 3, lo, hi, &cfg, x, NULL, NULL, NULL, &err),
                     EMA_ENODATA);
}

/* Straight line y = c0 + c1 t: the least-squares solution and its covariance have a closed form
 * (ordinary least squares), an independent reference for the LM and its standard errors. */
typedef struct line_data {
    int m;
    double t[12], y[12];
} line_data;

static int line_residual(const double *x, double *r, void *ctx)
{
    const line_data *d = ctx;
    for (int i = 0; i < d->m; i++)
        r[i] = x[0] + x[1] * d->t[i] - d->y[i];
    return 0;
}

static int degenerate_residual(const double *x, double *r, void *ctx)
{
    const line_data *d = ctx;
    for (int i = 0; i < d->m; i++)
        r[i] = (x[0] + x[1]) * d->t[i] - d->y[i]; /* only x0 + x1 is determined */
    return 0;
}

static void test_lm_linear_closed_form(void **state)
{
    (void)state;
    line_data d = {12, {0}, {0}};
    uint64_t rs = 0x2385;
    for (int i = 0; i < d.m; i++) {
        d.t[i] = 0.5 + 0.73 * i;
        d.y[i] = 1.9 - 0.61 * d.t[i] + 0.05 * ema_test_randn(&rs);
    }
    double st = 0, stt = 0, sy = 0, sty = 0;
    for (int i = 0; i < d.m; i++) {
        st += d.t[i], stt += d.t[i] * d.t[i], sy += d.y[i], sty += d.t[i] * d.y[i];
    }
    double det = d.m * stt - st * st;
    double c1 = (d.m * sty - st * sy) / det, c0 = (sy - c1 * st) / d.m;
    double rss = 0;
    for (int i = 0; i < d.m; i++)
        rss += (c0 + c1 * d.t[i] - d.y[i]) * (c0 + c1 * d.t[i] - d.y[i]);
    double s2 = rss / (d.m - 2);
    double se0 = sqrt(s2 * stt / det), se1 = sqrt(s2 * d.m / det);
    double cov01 = -s2 * st / det;

    ema_tire_fit_lm_config cfg = ema_tire_fit_lm_config_default();
    ema_tire_fit_lm_result res;
    double x[2] = {10.0, 3.0};
    assert_int_equal(ema_tire_fit_lm(line_residual, &d, 2, (size_t)d.m, x, &cfg, &res, NULL),
                     EMA_OK);
    assert_close(x[0], c0, 1e-8, 1e-10);
    assert_close(x[1], c1, 1e-8, 1e-10);
    assert_close(res.rss, rss, 1e-8, 0);
    assert_close(res.std_error[0], se0, 1e-6, 0);
    assert_close(res.std_error[1], se1, 1e-6, 0);
    assert_close(res.covariance[1], cov01, 1e-6, 0);
    assert_close(res.covariance[2], cov01, 1e-6, 0);

    /* a rank-deficient problem is reported, with x still fitted */
    ema_error err;
    double xd[2] = {0.1, 0.2};
    assert_int_equal(ema_tire_fit_lm(degenerate_residual, &d, 2, (size_t)d.m, xd, &cfg, &res,
                                     &err), EMA_ESINGULAR);
    assert_non_null(strstr(err.detail, "ill-conditioned"));
    assert_true(isnan(res.std_error[0]));
    /* fewer residuals than parameters */
    assert_int_equal(ema_tire_fit_lm(line_residual, &d, 2, 1, x, &cfg, &res, &err), EMA_EINVAL);
}

/* The bounded refinement: with the optimum inside the box it is the unbounded one; with the
 * slope's box excluding it, the slope ends on its bound (flagged, no standard error) and the
 * intercept is the least-squares one given that slope, with its own standard error. */
static void test_lm_bounded(void **state)
{
    (void)state;
    line_data d = {12, {0}, {0}};
    uint64_t rs = 0x2386;
    for (int i = 0; i < d.m; i++) {
        d.t[i] = 0.5 + 0.73 * i;
        d.y[i] = 1.9 - 0.61 * d.t[i] + 0.05 * ema_test_randn(&rs);
    }
    ema_tire_fit_lm_config cfg = ema_tire_fit_lm_config_default();
    ema_tire_fit_lm_result ru, rb;
    double xu[2] = {10.0, 3.0}, xb[2] = {10.0, 3.0};
    const double lo_wide[2] = {-100, -100}, hi_wide[2] = {100, 100};
    assert_int_equal(ema_tire_fit_lm(line_residual, &d, 2, (size_t)d.m, xu, &cfg, &ru, NULL),
                     EMA_OK);
    assert_int_equal(ema_tire_fit_lm_bounded(line_residual, &d, 2, (size_t)d.m, xb, lo_wide,
                                             hi_wide, &cfg, &rb, NULL),
                     EMA_OK);
    assert_close(xb[0], xu[0], 1e-8, 1e-10);
    assert_close(xb[1], xu[1], 1e-8, 1e-10);
    assert_close(rb.std_error[1], ru.std_error[1], 1e-6, 0);
    assert_int_equal(rb.at_bound[0] + rb.at_bound[1], 0);
    /* slope limited to [-0.5, 2]: the truth (-0.61) is outside */
    const double lo[2] = {-100, -0.5}, hi[2] = {100, 2.0};
    double x[2] = {10.0, 1.5};
    assert_int_equal(ema_tire_fit_lm_bounded(line_residual, &d, 2, (size_t)d.m, x, lo, hi, &cfg,
                                             &rb, NULL),
                     EMA_OK);
    double sy = 0, st = 0;
    for (int i = 0; i < d.m; i++)
        sy += d.y[i], st += d.t[i];
    double c0 = (sy + 0.5 * st) / d.m, rss = 0;
    for (int i = 0; i < d.m; i++)
        rss += (c0 - 0.5 * d.t[i] - d.y[i]) * (c0 - 0.5 * d.t[i] - d.y[i]);
    assert_close(x[1], -0.5, 0, 0);
    assert_close(x[0], c0, 1e-8, 1e-10);
    assert_int_equal(rb.at_bound[1], 1);
    assert_int_equal(rb.at_bound[0], 0);
    assert_true(isnan(rb.std_error[1]));
    assert_close(rb.std_error[0], sqrt(rss / (d.m - 1) / d.m), 1e-6, 0);
    /* a start outside the box is brought into it; bad bounds are refused */
    double xo[2] = {10.0, -7.0};
    assert_int_equal(ema_tire_fit_lm_bounded(line_residual, &d, 2, (size_t)d.m, xo, lo, hi, &cfg,
                                             &rb, NULL),
                     EMA_OK);
    assert_close(xo[1], -0.5, 0, 0);
    ema_error err;
    const double bad[2] = {0, 5};
    assert_int_equal(ema_tire_fit_lm_bounded(line_residual, &d, 2, (size_t)d.m, xo, bad, lo,
                                             &cfg, &rb, &err),
                     EMA_EINVAL);
    assert_non_null(strstr(err.detail, "bounds"));
}

/* ---- the tire model ---- */

/* Known parameters, away from the defaults (the centre of the search box). */
static void truth_params(ema_tire_params *t)
{
    ema_tire_params_default(t);
    t->bending_stiffness_n_m2 = 600.0;
    t->tension_n = 1.873e5;
    t->k1_n_per_m2 = 6.37e6;
    t->k2_n_per_m2 = 3.41e6;
}

/* Both families for n = lo..hi from the closed form, frequencies times (1 + noise N(0, 1)). */
static ema_tire_measured *model_modes(const ema_tire_params *t, int lo, int hi, double noise,
                                      uint64_t *rs)
{
    ema_tire_measured *m;
    assert_int_equal(ema_tire_measured_alloc(&m, (size_t)(2 * (hi - lo + 1)), NULL), EMA_OK);
    size_t k = 0;
    for (int n = lo; n <= hi; n++) {
        double f[2];
        assert_int_equal(ema_tire_continuous(t, n, f, NULL, NULL), EMA_OK);
        for (int fam = 0; fam < 2; fam++, k++) {
            m->modes[k].family = (ema_tire_family)fam;
            m->modes[k].n = n;
            m->modes[k].frequency_hz = f[fam] * (1.0 + (noise > 0 ? noise * ema_test_randn(rs) : 0));
        }
    }
    return m;
}

static const double *truth_value(const ema_tire_params *t, int id, double *buf)
{
    *buf = ema_tire_fit_param_get(t, id);
    return buf;
}

static void test_recover_known_parameters(void **state)
{
    (void)state;
    ema_tire_params t, start;
    truth_params(&t);
    ema_tire_params_default(&start);
    ema_tire_measured *m = model_modes(&t, 1, 10, 0, NULL);
    for (int method = EMA_TIRE_FIT_METHOD_GA; method <= EMA_TIRE_FIT_METHOD_GA_LM; method++) {
        for (uint64_t seed = 1; seed <= 3; seed++) {
            ema_tire_fit_config cfg = ema_tire_fit_config_default();
            cfg.method = (ema_tire_fit_method)method;
            cfg.use_n_min = 1;
            cfg.use_n_max = 10;
            cfg.ga.seed = seed;
            ema_tire_fit_result *r;
            assert_int_equal(ema_tire_fit_identify(m, &start, &cfg, &r, NULL), EMA_OK);
            assert_int_equal(r->n_free, 4);
            for (int j = 0; j < r->n_free; j++) {
                double v;
                truth_value(&t, r->free_id[j], &v);
                assert_close(r->value[j], v, method == EMA_TIRE_FIT_METHOD_GA ? 0.01 : 1e-6, 0);
            }
            for (size_t i = 0; i < m->n_modes; i++)
                assert_close(r->predicted_hz[i], m->modes[i].frequency_hz,
                             method == EMA_TIRE_FIT_METHOD_GA ? 1e-3 : 1e-9, 0);
            ema_tire_fit_result_free(r);
        }
    }
    ema_tire_measured_free(m);
    /* GA + LM also from the paper's 3..6 selection alone (8 modes, 4 parameters) */
    m = model_modes(&t, 3, 6, 0, NULL);
    ema_tire_fit_config cfg = ema_tire_fit_config_default();
    ema_tire_fit_result *r;
    assert_int_equal(ema_tire_fit_identify(m, &start, &cfg, &r, NULL), EMA_OK);
    for (int j = 0; j < r->n_free; j++) {
        double v;
        truth_value(&t, r->free_id[j], &v);
        assert_close(r->value[j], v, 1e-5, 0);
    }
    ema_tire_fit_result_free(r);
    ema_tire_measured_free(m);
}

static void test_standard_errors_cover_truth(void **state)
{
    (void)state;
    ema_tire_params t, start;
    truth_params(&t);
    ema_tire_params_default(&start);
    int covered[EMA_TIRE_FIT_N_PARAMS] = {0};
    const int n_seeds = 10;
    for (int s = 0; s < n_seeds; s++) {
        uint64_t rs = 0x9e3779b97f4a7c15ULL + 7919u * (uint64_t)s;
        ema_tire_measured *m = model_modes(&t, 1, 10, 0.002, &rs);
        ema_tire_fit_config cfg = ema_tire_fit_config_default();
        cfg.use_n_min = 1;
        cfg.use_n_max = 10;
        cfg.ga.seed = (uint64_t)s + 1;
        ema_tire_fit_result *r;
        assert_int_equal(ema_tire_fit_identify(m, &start, &cfg, &r, NULL), EMA_OK);
        for (int j = 0; j < r->n_free; j++) {
            double v;
            truth_value(&t, r->free_id[j], &v);
            assert_true(isfinite(r->std_error[j]) && r->std_error[j] > 0);
            /* the interval is built on the log-parameter: |ln(est / truth)| <= 2 se_log */
            if (fabs(log(r->value[j] / v)) <= 2.0 * r->rel_std_error[j])
                covered[j]++;
        }
        ema_tire_fit_result_free(r);
        ema_tire_measured_free(m);
    }
    /* 20 modes, 4 parameters: P(|t_16| < 2) = 0.94; at least 7 of 10 expected by far */
    for (int j = 0; j < 4; j++) {
        if (covered[j] < 7)
            fail_msg("parameter %d: the 2-sigma interval covers the truth in %d of %d runs", j,
                     covered[j], n_seeds);
    }
}

/* Fitted on the noisy n = 3..6 modes, the predictions of n = 1, 2, 7..10 carry standard errors
 * propagated from the parameter covariance: they cover the noise-free truth. */
static void test_prediction_errors_cover_truth(void **state)
{
    (void)state;
    ema_tire_params t, start;
    truth_params(&t);
    ema_tire_params_default(&start);
    int n_pred = 0, n_cov = 0;
    ema_tire_measured *exact = model_modes(&t, 1, 10, 0, NULL);
    for (int s = 0; s < 10; s++) {
        uint64_t rs = 0x243f6a8885a308d3ULL + 104729u * (uint64_t)s;
        ema_tire_measured *m = model_modes(&t, 1, 10, 0.002, &rs);
        ema_tire_fit_config cfg = ema_tire_fit_config_default();
        cfg.ga.seed = (uint64_t)s + 1;
        ema_tire_fit_result *r;
        assert_int_equal(ema_tire_fit_identify(m, &start, &cfg, &r, NULL), EMA_OK);
        for (size_t i = 0; i < m->n_modes; i++) {
            if (r->used[i])
                continue;
            assert_true(isfinite(r->predicted_std_hz[i]) && r->predicted_std_hz[i] > 0);
            n_pred++;
            if (fabs(r->predicted_hz[i] - exact->modes[i].frequency_hz) <=
                2.0 * r->predicted_std_hz[i])
                n_cov++;
        }
        ema_tire_fit_result_free(r);
        ema_tire_measured_free(m);
    }
    ema_tire_measured_free(exact);
    assert_int_equal(n_pred, 120);
    if (n_cov < 96)
        fail_msg("2-sigma prediction intervals cover the truth in %d of %d cases", n_cov, n_pred);
}

static ema_tire_measured *measured_table(void)
{
    char path[4096];
    ema_test_data(path, sizeof path, "tire/gl073a-measured-modes.csv");
    ema_tire_measured *m;
    ema_error err;
    ema_status st = ema_tire_measured_read(path, &m, &err);
    if (st != EMA_OK)
        fail_msg("%s", err.detail);
    return m;
}

typedef struct ms_ctx {
    const ema_tire_measured *m;
    ema_tire_params p;
    int lo, hi;
    size_t n_used;
} ms_ctx;

/* An independent objective for the multi-start reference: relative errors of the selected modes,
 * x = ln(EI, T, k1, k2). */
static int ms_residual(const double *x, double *r, void *vctx)
{
    ms_ctx *c = vctx;
    ema_tire_params q = c->p;
    q.bending_stiffness_n_m2 = exp(x[0]);
    q.tension_n = exp(x[1]);
    q.k1_n_per_m2 = exp(x[2]);
    q.k2_n_per_m2 = exp(x[3]);
    size_t k = 0;
    for (size_t i = 0; i < c->m->n_modes; i++) {
        const ema_tire_measured_mode *mm = &c->m->modes[i];
        if (mm->n < c->lo || mm->n > c->hi)
            continue;
        double f[2];
        if (ema_tire_continuous(&q, mm->n, f, NULL, NULL) != EMA_OK)
            return -1;
        r[k++] = f[mm->family] / mm->frequency_hz - 1.0;
    }
    return 0;
}

/* Lowest objective of LM runs from 24 log-uniform starts in the default search box. */
static double multistart_lm(const ema_tire_measured *m, int lo, int hi)
{
    ms_ctx c;
    memset(&c, 0, sizeof c);
    c.m = m;
    c.lo = lo;
    c.hi = hi;
    ema_tire_params_default(&c.p);
    for (size_t i = 0; i < m->n_modes; i++)
        c.n_used += m->modes[i].n >= lo && m->modes[i].n <= hi;
    ema_tire_fit_lm_config cfg = ema_tire_fit_lm_config_default();
    uint64_t rs = 0x51ab1e;
    double best = HUGE_VAL;
    for (int s = 0; s < 24; s++) {
        double x[4];
        for (int j = 0; j < 4; j++)
            x[j] = log(ema_tire_fit_param_get(&c.p, j)) + log(100.0) * (2.0 * ema_test_rand(&rs) - 1.0);
        ema_tire_fit_lm_result res;
        ema_status st = ema_tire_fit_lm(ms_residual, &c, 4, c.n_used, x, &cfg, &res, NULL);
        if ((st == EMA_OK || st == EMA_ESINGULAR) && res.rss < best)
            best = res.rss;
    }
    return best;
}

static void test_measured_table(void **state)
{
    (void)state;
    ema_tire_measured *m = measured_table();
    assert_int_equal(m->n_modes, 18);
    assert_int_equal(m->modes[8].family, EMA_TIRE_FAMILY_OPPOSITE);
    assert_int_equal(m->modes[8].n, 1);
    assert_close(m->modes[8].frequency_hz, 179.076, 0, 0);
    assert_close(m->modes[8].damping_ratio, 0.0213, 1e-12, 0);
    ema_tire_params start;
    ema_tire_params_default(&start);
    ema_tire_fit_config cfg = ema_tire_fit_config_default();
    ema_tire_fit_result *r1, *r2;
    assert_int_equal(ema_tire_fit_identify(m, &start, &cfg, &r1, NULL), EMA_OK);
    assert_int_equal(ema_tire_fit_identify(m, &start, &cfg, &r2, NULL), EMA_OK);
    /* the same seed gives the same result, bit for bit */
    assert_memory_equal(r1->value, r2->value, sizeof r1->value);
    assert_memory_equal(r1->std_error, r2->std_error, sizeof r1->std_error);
    assert_memory_equal(r1->history_best, r2->history_best, 301 * sizeof(double));
    assert_memory_equal(&r1->params, &r2->params, sizeof r1->params);
    assert_int_equal(r1->n_used, 8);
    /* the fit reaches the best that the model allows: the multi-start optimum */
    double ref = multistart_lm(m, 3, 6);
    assert_close(r1->objective, ref, 1e-6, 0);
    /* ... which reproduces the fitted 3..6 modes within 1.5 % (rms 0.93 %) */
    for (size_t i = 0; i < m->n_modes; i++)
        if (r1->used[i])
            assert_true(fabs(r1->error_pct[i]) < 1.5);
    /* the damping of the table goes into the parameters */
    assert_int_equal(r1->params.damping, EMA_TIRE_DAMPING_MODAL);
    assert_close(r1->params.zeta_same[1], 0.0192, 1e-12, 0);
    assert_close(r1->params.zeta_opposite[10], 0.0307, 1e-12, 0);
    assert_true(r1->params.zeta_opposite[11] < 0);
    /* a written file reads back to the same parameters */
    char dir[256], path[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/p.json", dir);
    assert_int_equal(ema_tire_params_write(path, &r1->params, NULL), EMA_OK);
    ema_tire_params back;
    assert_int_equal(ema_tire_params_read(path, &back, NULL), EMA_OK);
    assert_close(back.k1_n_per_m2, r1->params.k1_n_per_m2, 1e-13, 0);
    assert_close(back.zeta_same[5], 0.0242, 1e-12, 0);
    snprintf(path, sizeof path, "%s/h.csv", dir);
    assert_int_equal(ema_tire_fit_history_write(path, r1, NULL), EMA_OK);
    FILE *fp = fopen(path, "r");
    assert_non_null(fp);
    char line[256];
    int lines = 0;
    while (fgets(line, sizeof line, fp))
        lines++;
    fclose(fp);
    assert_int_equal(lines, 302);
    remove(path);
    snprintf(path, sizeof path, "%s/p.json", dir);
    remove(path);
    remove(dir);
    ema_tire_fit_result_free(r1);
    ema_tire_fit_result_free(r2);
    ema_tire_measured_free(m);
}

static void test_ga_reaches_multistart_optimum(void **state)
{
    (void)state;
    ema_tire_measured *m = measured_table();
    ema_tire_params start;
    ema_tire_params_default(&start);
    const int ranges[2][2] = {{3, 6}, {1, 10}};
    for (int k = 0; k < 2; k++) {
        double ref = multistart_lm(m, ranges[k][0], ranges[k][1]);
        for (uint64_t seed = 1; seed <= 5; seed++) {
            ema_tire_fit_config cfg = ema_tire_fit_config_default();
            cfg.method = EMA_TIRE_FIT_METHOD_GA;
            cfg.use_n_min = ranges[k][0];
            cfg.use_n_max = ranges[k][1];
            cfg.ga.seed = seed;
            ema_tire_fit_result *r;
            assert_int_equal(ema_tire_fit_identify(m, &start, &cfg, &r, NULL), EMA_OK);
            if (!(r->objective_ga <= 1.05 * ref))
                fail_msg("use %d-%d seed %d: GA objective %.6g, multi-start LM %.6g",
                         ranges[k][0], ranges[k][1], (int)seed, r->objective_ga, ref);
            assert_close(r->objective, r->objective_ga, 1e-12, 0);
            ema_tire_fit_result_free(r);
        }
    }
    ema_tire_measured_free(m);
}

/* ---- classification of shapes ---- */

#define NT 24
#define NS 4

/* Tread points every 15 degrees from 7.5 (nodes 1..24, tread 13 measured in -radial), sidewall
 * points at 10, 100, 190, 280 degrees (nodes 101..104), a rim point and a tangential DOF. */
static ema_mode_set *synthetic_set(size_t n_modes)
{
    ema_mode_set *s;
    size_t n_dof = NT + NS + 2;
    assert_int_equal(ema_mode_set_alloc(&s, n_modes, n_dof, NULL), EMA_OK);
    ema_point pts[NT + NS + 1];
    memset(pts, 0, sizeof pts);
    for (int i = 0; i < NT; i++) {
        pts[i].node = i + 1;
        strcpy(pts[i].part, "tread");
        pts[i].angle_deg = 7.5 + 15.0 * i;
        pts[i].direction = EMA_DIR_RADIAL;
        s->dof_node[i] = i + 1;
        s->dof_dir[i] = i == 12 ? -EMA_DIR_RADIAL : EMA_DIR_RADIAL;
    }
    for (int i = 0; i < NS; i++) {
        pts[NT + i].node = 101 + i;
        strcpy(pts[NT + i].part, "sidewall");
        pts[NT + i].angle_deg = 10.0 + 90.0 * i;
        pts[NT + i].direction = EMA_DIR_RADIAL;
        s->dof_node[NT + i] = 101 + i;
        s->dof_dir[NT + i] = EMA_DIR_RADIAL;
    }
    pts[NT + NS].node = 200;
    strcpy(pts[NT + NS].part, "rim");
    pts[NT + NS].angle_deg = 0.0;
    s->dof_node[NT + NS] = 200;
    s->dof_dir[NT + NS] = EMA_DIR_RADIAL;
    s->dof_node[NT + NS + 1] = 1;
    s->dof_dir[NT + NS + 1] = EMA_DIR_TANGENTIAL;
    assert_int_equal(ema_mode_set_set_points(s, pts, NT + NS + 1, NULL), EMA_OK);
    return s;
}

/* Shape cos(n theta + phi) at the tread, ratio * the same at the sidewall, 5 % noise, a random
 * complex phase, nonsense at the rim and on the tangential DOF. */
static void synthetic_shape(ema_mode_set *s, size_t k, int n, double ratio, uint64_t *rs)
{
    double phi = 6.283185307179586 * ema_test_rand(rs);
    double complex rot = cexp(I * 6.283185307179586 * ema_test_rand(rs)) * 2.385;
    for (size_t j = 0; j < s->n_dof; j++) {
        const ema_point *p = ema_mode_set_point(s, s->dof_node[j]);
        double th = p->angle_deg * M_PI / 180.0, w = cos(n * th + phi);
        double v;
        if (s->dof_dir[j] == EMA_DIR_TANGENTIAL || strcmp(p->part, "rim") == 0)
            v = 3.0 * ema_test_randn(rs);
        else
            v = (strcmp(p->part, "sidewall") == 0 ? ratio : 1.0) * w + 0.05 * ema_test_randn(rs);
        if (s->dof_dir[j] < 0)
            v = -v;
        s->modes[k].shape[j] = rot * v;
    }
    s->modes[k].frequency_hz = 50.0 + 10.0 * n + (ratio < 0 ? 130.0 : 0.0);
    s->modes[k].damping_ratio = 0.021;
}

static void test_classify_synthetic(void **state)
{
    (void)state;
    uint64_t rs = 0xc1a55;
    const int n_max = 8;
    ema_mode_set *s = synthetic_set((size_t)(2 * (n_max + 1)));
    for (int n = 0; n <= n_max; n++) {
        synthetic_shape(s, (size_t)(2 * n), n, 0.6, &rs);
        synthetic_shape(s, (size_t)(2 * n + 1), n, -0.45, &rs);
    }
    for (int n = 0; n <= n_max; n++)
        for (int f = 0; f < 2; f++) {
            ema_tire_classification c;
            assert_int_equal(ema_tire_mode_classify(s, (size_t)(2 * n + f), 0, &c, NULL), EMA_OK);
            assert_int_equal(c.n, n);
            assert_int_equal(c.family, f ? EMA_TIRE_FAMILY_OPPOSITE : EMA_TIRE_FAMILY_SAME);
            assert_int_equal(c.n_tread, NT);
            assert_int_equal(c.n_sidewall, NS);
            assert_true(c.harmonic_fraction > 0.95);
            /* 4 sidewall points with 5 % noise: the ratio is rough where they sit near nodes */
            assert_close(c.sidewall_ratio, f ? -0.45 : 0.6, 0.5, 0);
        }
    /* the same through an ema-modes-1 file and the measured-table reader */
    char dir[256], path[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/modes.json", dir);
    assert_int_equal(ema_modes_write(path, s, NULL), EMA_OK);
    ema_tire_measured *m;
    ema_error err;
    if (ema_tire_measured_read(path, &m, &err) != EMA_OK)
        fail_msg("%s", err.detail);
    assert_int_equal(m->n_modes, 2 * (n_max + 1));
    for (size_t i = 0; i < m->n_modes; i++) {
        assert_int_equal(m->modes[i].n, (int)i / 2);
        assert_int_equal(m->modes[i].family, (ema_tire_family)(i % 2));
        assert_close(m->modes[i].damping_ratio, 0.021, 1e-12, 0);
    }
    ema_tire_measured_free(m);
    remove(path);
    remove(dir);

    /* no sidewall DOF at all: the harmonic is found, the family is unknown */
    ema_tire_classification c;
    for (size_t j = NT; j < NT + NS; j++)
        s->dof_dir[j] = EMA_DIR_AXIAL;
    assert_int_equal(ema_tire_mode_classify(s, 6, 0, &c, NULL), EMA_OK);
    assert_int_equal(c.n, 3);
    assert_int_equal(c.family, EMA_TIRE_FAMILY_UNKNOWN);
    assert_int_equal(c.n_sidewall, 0);
    ema_error e2;
    assert_int_equal(ema_tire_mode_classify(s, 99, 0, &c, &e2), EMA_EINVAL);
    ema_mode_set_free(s);
}

/* The FD model labels its own modes (family from the sign of the tread/sidewall coupling, n from
 * its construction): the classification from the shapes alone finds the same labels. */
static void test_classify_model_modes(void **state)
{
    (void)state;
    ema_tire_params p;
    ema_tire_params_default(&p);
    ema_mode_set *s;
    assert_int_equal(ema_tire_modes(&p, 34, EMA_TIRE_SOLVER_DFT, 10, &s, NULL), EMA_OK);
    assert_true(s->n_modes >= 40);
    for (size_t k = 0; k < s->n_modes; k++) {
        ema_tire_classification c;
        ema_tire_family want;
        assert_int_equal(ema_tire_family_parse(s->modes[k].family, &want), 0);
        assert_int_equal(ema_tire_mode_classify(s, k, 0, &c, NULL), EMA_OK);
        assert_int_equal(c.n, s->modes[k].n);
        assert_int_equal(c.family, want);
        assert_true(c.harmonic_fraction > 0.999);
        s->modes[k].family[0] = '\0'; /* the table below must come from the shapes */
        s->modes[k].n = -1;
    }
    ema_tire_measured *m;
    assert_int_equal(ema_tire_measured_from_modes(s, &m, NULL), EMA_OK);
    assert_int_equal(m->n_modes, s->n_modes);
    /* each classified mode has the frequency of the FD spectrum at its (family, n); the cos
     * member of a doublet has its pattern at 0 degrees, the sin member at 90 / n */
    double fs[18], fo[18];
    assert_int_equal(ema_tire_fd_spectrum(&p, 34, fs, fo, NULL), EMA_OK);
    int n_cos = 0, n_sin = 0;
    for (size_t i = 0; i < m->n_modes; i++) {
        const ema_tire_measured_mode *mm = &m->modes[i];
        assert_close(mm->frequency_hz, mm->family == EMA_TIRE_FAMILY_SAME ? fs[mm->n] : fo[mm->n],
                     1e-9, 0);
        assert_int_equal(mm->n_tread_points, 34);
        if (mm->n == 0) {
            assert_true(isnan(mm->pattern_angle_deg));
            continue;
        }
        double period = 360.0 / mm->n, a = mm->pattern_angle_deg;
        assert_true(a >= 0 && a < period);
        double d0 = fmin(a, period - a), d90 = fabs(a - 90.0 / mm->n);
        assert_true(d0 < 1e-6 || d90 < 1e-6);
        n_cos += d0 < 1e-6;
        n_sin += d90 < 1e-6;
    }
    assert_int_equal(n_cos, 20); /* n = 1..10, both families */
    assert_int_equal(n_sin, 20);
    /* the optional per-mode uncertainty of an ema-modes-1 file goes to the mode of that index */
    char dir[256], path[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/modes.json", dir);
    assert_int_equal(ema_modes_write(path, s, NULL), EMA_OK);
    json_t *root = json_load_file(path, 0, NULL);
    assert_non_null(root);
    json_object_set_new(json_array_get(json_object_get(root, "modes"), 2),
                        "frequency_uncertainty_hz", json_real(0.0421));
    assert_int_equal(json_dump_file(root, path, 0), 0);
    json_decref(root);
    ema_tire_measured *mf;
    assert_int_equal(ema_tire_measured_read(path, &mf, NULL), EMA_OK);
    int seen = 0;
    for (size_t i = 0; i < mf->n_modes; i++) {
        if (mf->modes[i].order == 3)
            assert_close(mf->modes[i].frequency_uncertainty_hz, 0.0421, 0, 0), seen++;
        else
            assert_true(isnan(mf->modes[i].frequency_uncertainty_hz));
    }
    assert_int_equal(seen, 1);
    ema_tire_measured_free(mf);
    remove(path);
    remove(dir);
    ema_tire_measured_free(m);
    ema_mode_set_free(s);
}

/* The modes of full (the FD model of 102 segments) seen at every third segment: 34 tread and 34
 * sidewall points, the model's frequencies, damping and shapes, indices 1..; extra modes more
 * at the end, zeroed, for the caller to fill. */
static ema_mode_set *at_every_third_segment(const ema_mode_set *full, size_t extra)
{
    size_t keep[68], nk = 0;
    for (size_t j = 0; j < full->n_dof; j++) {
        int node = full->dof_node[j];
        int seg = node >= EMA_TIRE_SIDEWALL_NODE0 ? node - EMA_TIRE_SIDEWALL_NODE0
                                                  : node - EMA_TIRE_TREAD_NODE0;
        if (seg % 3 == 0) {
            assert_true(nk < 68);
            keep[nk++] = j;
        }
    }
    assert_int_equal(nk, 68);
    ema_mode_set *s;
    assert_int_equal(ema_mode_set_alloc(&s, full->n_modes + extra, nk, NULL), EMA_OK);
    assert_int_equal(ema_mode_set_set_points(s, full->points, full->n_points, NULL), EMA_OK);
    for (size_t j = 0; j < nk; j++) {
        s->dof_node[j] = full->dof_node[keep[j]];
        s->dof_dir[j] = full->dof_dir[keep[j]];
    }
    for (size_t k = 0; k < s->n_modes; k++) {
        s->modes[k].index = (int)k + 1;
        if (k >= full->n_modes)
            continue;
        s->modes[k].frequency_hz = full->modes[k].frequency_hz;
        s->modes[k].damping_ratio = full->modes[k].damping_ratio;
        for (size_t j = 0; j < nk; j++)
            s->modes[k].shape[j] = full->modes[k].shape[keep[j]];
    }
    return s;
}

/* Folded wavenumbers: the FD model of 102 segments (wavenumbers 0..20) seen at every third
 * segment, 34 tread and 34 sidewall points. On 34 points n = 18..20 have the patterns of
 * 16..14; ema_tire_modes_classify gives every mode the model's own family and n back, both
 * members of each doublet included. */
static void test_classify_folded(void **state)
{
    (void)state;
    ema_tire_params p;
    ema_tire_params_default(&p);
    ema_mode_set *full;
    assert_int_equal(ema_tire_modes(&p, 102, EMA_TIRE_SOLVER_DFT, 20, &full, NULL), EMA_OK);
    ema_mode_set *s = at_every_third_segment(full, 0);
    int folded = 0;
    for (size_t k = 0; k < full->n_modes; k++)
        folded += full->modes[k].n > 17;
    assert_true(folded >= 12); /* both families, n = 18..20, doublets */
    size_t n_ok = ema_tire_modes_classify(s);
    size_t want = 0;
    for (size_t k = 0; k < s->n_modes; k++) {
        int n = full->modes[k].n;
        if (n == 17)
            continue; /* the DFT of 34 points resolves n <= 16 only */
        want++;
        if (s->modes[k].n != n || strcmp(s->modes[k].family, full->modes[k].family) != 0)
            fail_msg("mode at %.3f Hz (%s n = %d): classified %s n = %d",
                     full->modes[k].frequency_hz, full->modes[k].family, n, s->modes[k].family,
                     s->modes[k].n);
    }
    assert_int_equal(n_ok, want);
    ema_mode_set_free(s);
    ema_mode_set_free(full);
}

/* The order rule: the FD model of 102 segments at 34 points (wavenumbers 0..12) with two extra
 * modes. A copy of the same-direction n = 10 shape with the sidewall reversed at 171 Hz (the
 * family of a weak identified shape come out wrong: "opposite-direction n = 10", below the
 * family's n = 0 at 188 Hz) gets no label, and the model's opposite-direction n = 10 keeps its
 * n instead of being folded to 24. A copy of the same-direction n = 1 shape at 120 Hz (the rim
 * mode of a flexible rim) keeps n = 1. Every model mode keeps its own labels. */
static void test_classify_order(void **state)
{
    (void)state;
    ema_tire_params p;
    ema_tire_params_default(&p);
    ema_mode_set *full;
    assert_int_equal(ema_tire_modes(&p, 102, EMA_TIRE_SOLVER_DFT, 12, &full, NULL), EMA_OK);
    ema_mode_set *s = at_every_third_segment(full, 2);
    size_t src[2] = {SIZE_MAX, SIZE_MAX};
    for (size_t k = 0; k < full->n_modes; k++) {
        const ema_mode *m = &full->modes[k];
        if (strcmp(m->family, "same-direction") == 0 && m->n == 10 && src[0] == SIZE_MAX)
            src[0] = k;
        if (strcmp(m->family, "same-direction") == 0 && m->n == 1 && src[1] == SIZE_MAX)
            src[1] = k;
    }
    assert_true(src[0] != SIZE_MAX && src[1] != SIZE_MAX);
    for (size_t e = 0; e < 2; e++) {
        ema_mode *d = &s->modes[full->n_modes + e];
        d->frequency_hz = e == 0 ? 171.0 : 120.0;
        d->damping_ratio = 0.02;
        for (size_t j = 0; j < s->n_dof; j++) {
            double complex v = s->modes[src[e]].shape[j];
            int side = s->dof_node[j] >= EMA_TIRE_SIDEWALL_NODE0;
            d->shape[j] = e == 0 && side ? -v : v;
        }
    }
    ema_tire_modes_classify(s);
    for (size_t k = 0; k < full->n_modes; k++)
        if (s->modes[k].n != full->modes[k].n ||
            strcmp(s->modes[k].family, full->modes[k].family) != 0)
            fail_msg("model mode at %.3f Hz (%s n = %d): classified %s n = %d",
                     full->modes[k].frequency_hz, full->modes[k].family, full->modes[k].n,
                     s->modes[k].family, s->modes[k].n);
    const ema_mode *bogus = &s->modes[full->n_modes], *rim = &s->modes[full->n_modes + 1];
    assert_int_equal(bogus->n, -1);
    assert_string_equal(bogus->family, "");
    assert_int_equal(rim->n, 1);
    assert_string_equal(rim->family, "same-direction");
    ema_mode_set_free(s);
    ema_mode_set_free(full);
}

/* ---- bad input ---- */

static void write_file(const char *path, const char *text)
{
    FILE *fp = fopen(path, "w");
    assert_non_null(fp);
    fputs(text, fp);
    fclose(fp);
}

static void test_bad_input(void **state)
{
    (void)state;
    char dir[256], path[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/m.csv", dir);
    ema_tire_measured *m = NULL;
    ema_error err;

    write_file(path, "order,family,sections,frequency_hz,damping_pct\n");
    assert_int_equal(ema_tire_measured_read(path, &m, &err), EMA_ENODATA);
    assert_non_null(strstr(err.detail, "no mode rows"));

    write_file(path, "order,family,sections,frequency_hz,damping_pct\n"
                     "1,same-direction,1,55.576,1.92\n"
                     "2,same-direction,2,abc,1.63\n");
    assert_int_equal(ema_tire_measured_read(path, &m, &err), EMA_EFORMAT);
    assert_non_null(strstr(err.detail, "line 3"));
    assert_non_null(strstr(err.detail, "frequency_hz"));
    assert_non_null(strstr(err.detail, "m.csv"));

    write_file(path, "# comment\norder,family,sections,frequency_hz\n"
                     "1,sideways,1,55.576\n");
    assert_int_equal(ema_tire_measured_read(path, &m, &err), EMA_EFORMAT);
    assert_non_null(strstr(err.detail, "line 3"));
    assert_non_null(strstr(err.detail, "family"));

    write_file(path, "order,family,sections,frequency_hz\n1,same-direction,1\n");
    assert_int_equal(ema_tire_measured_read(path, &m, &err), EMA_EFORMAT);
    assert_non_null(strstr(err.detail, "line 2"));

    write_file(path, "mode,f\n1,55.5\n");
    assert_int_equal(ema_tire_measured_read(path, &m, &err), EMA_EFORMAT);
    assert_non_null(strstr(err.detail, "header"));

    write_file(path, "family,sections,frequency_hz\nsame-direction,-2,55\n");
    assert_int_equal(ema_tire_measured_read(path, &m, &err), EMA_EFORMAT);
    assert_non_null(strstr(err.detail, "sections"));

    snprintf(path, sizeof path, "%s/missing.csv", dir);
    assert_int_equal(ema_tire_measured_read(path, &m, &err), EMA_EIO);

    /* the optional uncertainty column: read where given, NaN where empty, refused when not a
     * number > 0 */
    snprintf(path, sizeof path, "%s/m.csv", dir);
    write_file(path, "family,sections,frequency_hz,frequency_uncertainty_hz\n"
                     "same-direction,1,55.576,0.0213\nsame-direction,2,65.951,\n");
    assert_int_equal(ema_tire_measured_read(path, &m, &err), EMA_OK);
    assert_close(m->modes[0].frequency_uncertainty_hz, 0.0213, 0, 0);
    assert_true(isnan(m->modes[1].frequency_uncertainty_hz));
    assert_int_equal(m->modes[0].n_tread_points, 0);
    ema_tire_measured_free(m);
    write_file(path, "family,sections,frequency_hz,frequency_uncertainty_hz\n"
                     "same-direction,1,55.576,-1\n");
    assert_int_equal(ema_tire_measured_read(path, &m, &err), EMA_EFORMAT);
    assert_non_null(strstr(err.detail, "line 2: frequency_uncertainty_hz"));

    /* a valid table without any mode in the use range */
    snprintf(path, sizeof path, "%s/m.csv", dir);
    write_file(path, "family,sections,frequency_hz\nsame-direction,1,55.576\n"
                     "opposite-direction,1,179.076\n");
    assert_int_equal(ema_tire_measured_read(path, &m, &err), EMA_OK);
    ema_tire_params start;
    ema_tire_params_default(&start);
    ema_tire_fit_config cfg = ema_tire_fit_config_default();
    ema_tire_fit_result *r = (ema_tire_fit_result *)&cfg;
    assert_int_equal(ema_tire_fit_identify(m, &start, &cfg, &r, &err), EMA_ENODATA);
    assert_null(r);
    assert_non_null(strstr(err.detail, "3 <= n <= 6"));
    /* two modes for four parameters */
    cfg.use_n_min = 1;
    cfg.use_n_max = 1;
    assert_int_equal(ema_tire_fit_identify(m, &start, &cfg, &r, &err), EMA_EINVAL);
    ema_tire_measured_free(m);
    remove(path);
    remove(dir);

    /* impossible parameters and settings */
    m = measured_table();
    cfg = ema_tire_fit_config_default();
    ema_tire_params bad = start;
    bad.k1_n_per_m2 = -3.0;
    assert_int_equal(ema_tire_fit_identify(m, &bad, &cfg, &r, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "k1_n_per_m2"));
    bad = start;
    bad.bending_stiffness_n_m2 = 0.0; /* allowed by the model, but no log-scaled box around 0 */
    assert_int_equal(ema_tire_fit_identify(m, &bad, &cfg, &r, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "EI"));
    cfg.lower[EMA_TIRE_FIT_EI] = 1.0;
    cfg.upper[EMA_TIRE_FIT_EI] = 1e4;
    assert_int_equal(ema_tire_fit_identify(m, &bad, &cfg, &r, &err), EMA_OK);
    ema_tire_fit_result_free(r);
    cfg = ema_tire_fit_config_default();
    cfg.search_factor = 1.0;
    assert_int_equal(ema_tire_fit_identify(m, &start, &cfg, &r, &err), EMA_EINVAL);
    cfg = ema_tire_fit_config_default();
    cfg.ga.mutation_rate = 1.5;
    assert_int_equal(ema_tire_fit_identify(m, &start, &cfg, &r, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "mutation_rate"));
    cfg = ema_tire_fit_config_default();
    cfg.use_n_min = 7;
    cfg.use_n_max = 2;
    assert_int_equal(ema_tire_fit_identify(m, &start, &cfg, &r, &err), EMA_EINVAL);
    /* stiffnesses and masses together: only ratios are determined, the fit is singular */
    cfg = ema_tire_fit_config_default();
    cfg.use_n_min = 1;
    cfg.use_n_max = 10;
    cfg.free_mask = 0x3f;
    assert_int_equal(ema_tire_fit_identify(m, &start, &cfg, &r, &err), EMA_ESINGULAR);
    assert_non_null(r);
    assert_true(isnan(r->std_error[0]));
    ema_tire_fit_result_free(r);
    ema_tire_measured_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ga_known_minima),
        cmocka_unit_test(test_lm_linear_closed_form),
        cmocka_unit_test(test_lm_bounded),
        cmocka_unit_test(test_recover_known_parameters),
        cmocka_unit_test(test_standard_errors_cover_truth),
        cmocka_unit_test(test_prediction_errors_cover_truth),
        cmocka_unit_test(test_measured_table),
        cmocka_unit_test(test_ga_reaches_multistart_optimum),
        cmocka_unit_test(test_classify_synthetic),
        cmocka_unit_test(test_classify_model_modes),
        cmocka_unit_test(test_classify_folded),
        cmocka_unit_test(test_classify_order),
        cmocka_unit_test(test_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
