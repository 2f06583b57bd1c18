/* Identification of the tire model from measured modal frequencies: a seeded real-coded genetic
 * algorithm and a Levenberg-Marquardt refinement with Jacobian standard errors
 * (docs/tire-fit.md). The measured-mode tables and the shape classification are in
 * tire_measured.c. */
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ema/io.h"
#include "ema/tire_fit.h"
#include "internal.h"

/* ---- random numbers: PCG32 (O'Neill), state in a struct ---- */

typedef struct pcg32 {
    uint64_t state, inc;
} pcg32;

static uint32_t pcg32_next(pcg32 *r)
{
    uint64_t old = r->state;
    r->state = old * 6364136223846793005ULL + r->inc;
    uint32_t xs = (uint32_t)(((old >> 18u) ^ old) >> 27u);
    uint32_t rot = (uint32_t)(old >> 59u);
    return (xs >> rot) | (xs << ((32u - rot) & 31u));
}

static void pcg32_seed(pcg32 *r, uint64_t seed, uint64_t stream)
{
    r->state = 0;
    r->inc = (stream << 1u) | 1u;
    pcg32_next(r);
    r->state += seed;
    pcg32_next(r);
}

/* Uniform in [0, 1) with 53 random bits. */
static double pcg32_uniform(pcg32 *r)
{
    uint64_t a = pcg32_next(r) >> 5, b = pcg32_next(r) >> 6;
    return ((double)a * 67108864.0 + (double)b) * (1.0 / 9007199254740992.0);
}

/* ---- genetic algorithm ---- */

ema_tire_fit_ga_config ema_tire_fit_ga_config_default(void)
{
    ema_tire_fit_ga_config c;
    c.population = 20;
    c.generations = 300;
    c.generation_gap = 0.9;
    c.crossover_rate = 0.7;
    c.mutation_rate = 0.1;
    c.differential_rate = 0.5;
    c.seed = 1;
    return c;
}

/* Ranking order: finite costs ascending, non-finite last, ties by index (deterministic). */
typedef struct rank_entry {
    double f;
    int i;
} rank_entry;

static int rank_cmp(const void *a, const void *b)
{
    const rank_entry *x = a, *y = b;
    int fx = isfinite(x->f), fy = isfinite(y->f);
    if (fx != fy)
        return fx ? -1 : 1;
    if (fx && x->f != y->f)
        return x->f < y->f ? -1 : 1;
    return (x->i > y->i) - (x->i < y->i);
}

static double reflect01(double u)
{
    for (int k = 0; k < 4 && (u < 0.0 || u > 1.0); k++) {
        if (u < 0.0)
            u = -u;
        if (u > 1.0)
            u = 2.0 - u;
    }
    return u < 0.0 ? 0.0 : (u > 1.0 ? 1.0 : u);
}

static void history_stats(const double *f, int n, double *best, double *mean)
{
    double b = HUGE_VAL, s = 0.0;
    int k = 0;
    for (int i = 0; i < n; i++)
        if (isfinite(f[i])) {
            b = f[i] < b ? f[i] : b;
            s += f[i];
            k++;
        }
    *best = k ? b : NAN;
    *mean = k ? s / k : NAN;
}

/* The search works in unit coordinates u in [0, 1]^p, x = lower + u (upper - lower). */
static double ga_eval(ema_tire_fit_cost_fn cost, void *ctx, size_t p, const double *lo,
                      const double *hi, const double *u, double *x)
{
    for (size_t j = 0; j < p; j++)
        x[j] = lo[j] + u[j] * (hi[j] - lo[j]);
    double f = cost(x, ctx);
    return isfinite(f) ? f : HUGE_VAL;
}

ema_status ema_tire_fit_ga(ema_tire_fit_cost_fn cost, void *ctx, size_t n_par,
                           const double *lower, const double *upper,
                           const ema_tire_fit_ga_config *cfg, double *x_best, double *f_best,
                           double *history_best, double *history_mean, ema_error *err)
{
    if (!cost || !lower || !upper || !cfg || !x_best)
        return ema_fail(err, EMA_EINVAL, "genetic algorithm: NULL argument");
    if (n_par < 1 || n_par > EMA_TIRE_FIT_MAX_PAR)
        return ema_fail(err, EMA_EINVAL, "genetic algorithm: %zu parameters: expected 1..%d",
                        n_par, EMA_TIRE_FIT_MAX_PAR);
    if (cfg->population < 4 || cfg->population > 10000)
        return ema_fail(err, EMA_EINVAL, "population = %d: expected 4..10000", cfg->population);
    if (cfg->generations < 1 || cfg->generations > 1000000)
        return ema_fail(err, EMA_EINVAL, "generations = %d: expected 1..1000000",
                        cfg->generations);
    if (!(cfg->generation_gap > 0.0 && cfg->generation_gap <= 1.0))
        return ema_fail(err, EMA_EINVAL, "generation_gap = %g: expected in (0, 1]",
                        cfg->generation_gap);
    if (!(cfg->crossover_rate >= 0.0 && cfg->crossover_rate <= 1.0))
        return ema_fail(err, EMA_EINVAL, "crossover_rate = %g: expected in [0, 1]",
                        cfg->crossover_rate);
    if (!(cfg->mutation_rate >= 0.0 && cfg->mutation_rate <= 1.0))
        return ema_fail(err, EMA_EINVAL, "mutation_rate = %g: expected in [0, 1]",
                        cfg->mutation_rate);
    if (!(cfg->differential_rate >= 0.0 && cfg->differential_rate <= 1.0))
        return ema_fail(err, EMA_EINVAL, "differential_rate = %g: expected in [0, 1]",
                        cfg->differential_rate);
    for (size_t j = 0; j < n_par; j++)
        if (!(isfinite(lower[j]) && isfinite(upper[j]) && lower[j] < upper[j]))
            return ema_fail(err, EMA_EINVAL,
                            "bounds of parameter %zu: [%g, %g]: expected finite, lower < upper", j,
                            lower[j], upper[j]);

    const int np = cfg->population;
    const size_t p = n_par;
    int n_off = (int)lround(cfg->generation_gap * np);
    if (n_off < 2)
        n_off = 2;
    if (n_off > np)
        n_off = np;
    double *pop = ema_calloc((size_t)np * p, sizeof *pop);
    double *off = ema_calloc((size_t)n_off * p, sizeof *off);
    double *f = ema_calloc((size_t)np, sizeof *f);
    double *f_off = ema_calloc((size_t)n_off, sizeof *f_off);
    double *fit_cum = ema_calloc((size_t)np, sizeof *fit_cum);
    int *sel = ema_calloc((size_t)n_off, sizeof *sel);
    rank_entry *rank = ema_calloc((size_t)np, sizeof *rank);
    if (!pop || !off || !f || !f_off || !fit_cum || !sel || !rank) {
        free(pop), free(off), free(f), free(f_off), free(fit_cum), free(sel), free(rank);
        return ema_fail(err, EMA_ENOMEM, "genetic algorithm: out of memory");
    }
    pcg32 rng;
    pcg32_seed(&rng, cfg->seed, 0x5eed7a1e5ULL);
    double x[EMA_TIRE_FIT_MAX_PAR], u_best[EMA_TIRE_FIT_MAX_PAR] = {0};
    double fb = HUGE_VAL;

    for (int i = 0; i < np; i++) {
        for (size_t j = 0; j < p; j++)
            pop[i * p + j] = pcg32_uniform(&rng);
        f[i] = ga_eval(cost, ctx, p, lower, upper, &pop[i * p], x);
        if (f[i] < fb) {
            fb = f[i];
            memcpy(u_best, &pop[i * p], p * sizeof *u_best);
        }
    }
    if (history_best || history_mean) {
        double b, m;
        history_stats(f, np, &b, &m);
        if (history_best)
            history_best[0] = isfinite(b) && b < HUGE_VAL ? b : NAN;
        if (history_mean)
            history_mean[0] = m;
    }

    for (int g = 1; g <= cfg->generations; g++) {
        /* linear ranking, selective pressure 2: fitness 2 (N - 1 - r) / (N - 1) for rank r */
        for (int i = 0; i < np; i++)
            rank[i].f = f[i], rank[i].i = i;
        qsort(rank, (size_t)np, sizeof *rank, rank_cmp);
        double cum = 0.0;
        for (int r = 0; r < np; r++) {
            cum += 2.0 * (double)(np - 1 - r) / (double)(np - 1);
            fit_cum[r] = cum;
        }
        /* stochastic universal sampling of n_off parents */
        double step = cum / n_off, ptr = pcg32_uniform(&rng) * step;
        for (int k = 0, r = 0; k < n_off; k++, ptr += step) {
            while (r < np - 1 && fit_cum[r] <= ptr)
                r++;
            sel[k] = rank[r].i;
        }
        for (int k = n_off - 1; k > 0; k--) { /* shuffle the mating order */
            int j = (int)(pcg32_uniform(&rng) * (k + 1));
            int t = sel[k];
            sel[k] = sel[j];
            sel[j] = t;
        }
        /* extended intermediate recombination: child = a + s (b - a), s in [-0.25, 1.25] */
        for (int k = 0; k < n_off; k += 2) {
            const double *pa = &pop[sel[k] * p];
            const double *pb = k + 1 < n_off ? &pop[sel[k + 1] * p] : pa;
            double *ca = &off[k * p], *cb = k + 1 < n_off ? &off[(k + 1) * p] : NULL;
            if (k + 1 < n_off && pcg32_uniform(&rng) < cfg->crossover_rate) {
                for (size_t j = 0; j < p; j++) {
                    double s1 = -0.25 + 1.5 * pcg32_uniform(&rng);
                    double s2 = -0.25 + 1.5 * pcg32_uniform(&rng);
                    ca[j] = reflect01(pa[j] + s1 * (pb[j] - pa[j]));
                    cb[j] = reflect01(pb[j] + s2 * (pa[j] - pb[j]));
                }
            } else {
                memcpy(ca, pa, p * sizeof *ca);
                if (cb)
                    memcpy(cb, pb, p * sizeof *cb);
            }
        }
        /* breeder-GA mutation: u +- 0.1 sum_{i<16} a_i 2^-i, a_i = 1 with probability 1/16 */
        for (int k = 0; k < n_off; k++) {
            for (size_t j = 0; j < p; j++) {
                if (pcg32_uniform(&rng) >= cfg->mutation_rate)
                    continue;
                double delta = 0.0;
                for (int i = 0; i < 16; i++)
                    if (pcg32_uniform(&rng) < 1.0 / 16.0)
                        delta += ldexp(1.0, -i);
                double sgn = pcg32_uniform(&rng) < 0.5 ? -1.0 : 1.0;
                off[k * p + j] = reflect01(off[k * p + j] + sgn * 0.1 * delta);
            }
            /* differential perturbation: the whole vector moves by F (a - b) for two random
             * members a, b of the population, so steps follow the population's own spread and
             * orientation (narrow, oblique valleys) */
            if (pcg32_uniform(&rng) < cfg->differential_rate) {
                int a = (int)(pcg32_uniform(&rng) * np), b = (int)(pcg32_uniform(&rng) * np);
                double F = 0.5 + 0.5 * pcg32_uniform(&rng);
                for (size_t j = 0; j < p; j++)
                    off[k * p + j] =
                        reflect01(off[k * p + j] + F * (pop[a * p + j] - pop[b * p + j]));
            }
            f_off[k] = ga_eval(cost, ctx, p, lower, upper, &off[k * p], x);
            if (f_off[k] < fb) {
                fb = f_off[k];
                memcpy(u_best, &off[k * p], p * sizeof *u_best);
            }
        }
        /* reinsertion: the offspring replace the worst n_off individuals */
        for (int k = 0; k < n_off; k++) {
            int i = rank[np - 1 - k].i;
            memcpy(&pop[i * p], &off[k * p], p * sizeof *pop);
            f[i] = f_off[k];
        }
        if (history_best || history_mean) {
            double b, m;
            history_stats(f, np, &b, &m);
            if (history_best)
                history_best[g] = isfinite(b) && b < HUGE_VAL ? b : NAN;
            if (history_mean)
                history_mean[g] = m;
        }
    }
    free(pop), free(off), free(f), free(f_off), free(fit_cum), free(sel), free(rank);
    if (!(fb < HUGE_VAL))
        return ema_fail(err, EMA_ENODATA,
                        "genetic algorithm: the objective was not finite anywhere it was tried");
    for (size_t j = 0; j < p; j++)
        x_best[j] = lower[j] + u_best[j] * (upper[j] - lower[j]);
    if (f_best)
        *f_best = fb;
    return EMA_OK;
}

/* ---- Levenberg-Marquardt ---- */

ema_tire_fit_lm_config ema_tire_fit_lm_config_default(void)
{
    ema_tire_fit_lm_config c;
    c.max_iterations = 200;
    c.rtol = 1e-14;
    c.xtol = 1e-12;
    c.diff_step = 1e-6;
    c.rcond_min = 1e-8;
    return c;
}

static double sumsq(const double *r, size_t m)
{
    double s = 0.0;
    for (size_t i = 0; i < m; i++)
        s += r[i] * r[i];
    return s;
}

/* Central-difference Jacobian (m x p, column-major); one-sided where a side fails. Returns 0, or
 * -1 when a column cannot be evaluated at all. */
static int jacobian(ema_tire_fit_residual_fn fn, void *ctx, size_t p, size_t m, const double *x,
                    const double *r0, double h, double *J, double *rp, double *rm)
{
    double xt[EMA_TIRE_FIT_MAX_PAR];
    memcpy(xt, x, p * sizeof *xt);
    for (size_t j = 0; j < p; j++) {
        xt[j] = x[j] + h;
        int okp = fn(xt, rp, ctx) == 0;
        xt[j] = x[j] - h;
        int okm = fn(xt, rm, ctx) == 0;
        xt[j] = x[j];
        for (size_t i = 0; i < m; i++) {
            if (okp && okm)
                J[i + j * m] = (rp[i] - rm[i]) / (2.0 * h);
            else if (okp)
                J[i + j * m] = (rp[i] - r0[i]) / h;
            else if (okm)
                J[i + j * m] = (r0[i] - rm[i]) / h;
            else
                return -1;
        }
    }
    return 0;
}

/* Standard errors from the SVD of J restricted to the parameters not held at a bound (free[j]):
 * cov = sigma^2 V S^-2 V^T, sigma^2 = rss / (m - p_free); held parameters get NaN. */
static ema_status lm_covariance(const double *J, size_t m, size_t p, const int *held, double rss,
                                const ema_tire_fit_lm_config *cfg, ema_tire_fit_lm_result *res,
                                ema_error *err)
{
    for (size_t j = 0; j < p * p; j++)
        res->covariance[j] = NAN;
    for (size_t j = 0; j < p; j++)
        res->std_error[j] = NAN;
    size_t idx[EMA_TIRE_FIT_MAX_PAR], pf = 0;
    for (size_t j = 0; j < p; j++)
        if (!held || !held[j])
            idx[pf++] = j;
    res->condition_number = NAN;
    if (pf == 0)
        return EMA_OK; /* every parameter at a bound: nothing to estimate */
    double *a = ema_calloc(m * pf, sizeof *a);
    if (!a)
        return ema_fail(err, EMA_ENOMEM, "standard errors: out of memory");
    for (size_t k = 0; k < pf; k++)
        memcpy(a + k * m, J + idx[k] * m, m * sizeof *a);
    double s[EMA_TIRE_FIT_MAX_PAR], vt[EMA_TIRE_FIT_MAX_PAR * EMA_TIRE_FIT_MAX_PAR],
        superb[EMA_TIRE_FIT_MAX_PAR], u_dummy[1];
    lapack_int info = LAPACKE_dgesvd(LAPACK_COL_MAJOR, 'N', 'A', (lapack_int)m, (lapack_int)pf, a,
                                     (lapack_int)m, s, u_dummy, 1, vt, (lapack_int)pf, superb);
    free(a);
    if (info < 0)
        return ema_fail(err, EMA_EINTERNAL, "dgesvd: argument %d is invalid", (int)-info);
    if (info > 0)
        return ema_fail(err, EMA_ENOCONV, "dgesvd: the SVD of the Jacobian did not converge");
    res->condition_number = s[pf - 1] > 0 ? s[0] / s[pf - 1] : INFINITY;
    if (!(s[0] > 0) || !(s[pf - 1] > cfg->rcond_min * s[0]))
        return ema_fail(err, EMA_ESINGULAR,
                        "Jacobian of the residuals is singular or ill-conditioned (condition "
                        "number %.3g): the data do not determine every free parameter",
                        res->condition_number);
    if (m == pf)
        return EMA_OK; /* no degree of freedom left for sigma^2 */
    double sigma2 = rss / (double)(m - pf);
    for (size_t j = 0; j < pf; j++)
        for (size_t l = 0; l < pf; l++) {
            double c = 0.0;
            for (size_t k = 0; k < pf; k++)
                c += vt[k + j * pf] * vt[k + l * pf] / (s[k] * s[k]);
            res->covariance[idx[j] + idx[l] * p] = sigma2 * c;
        }
    for (size_t j = 0; j < pf; j++)
        res->std_error[idx[j]] = sqrt(res->covariance[idx[j] + idx[j] * p]);
    return EMA_OK;
}

static ema_status lm_check(ema_tire_fit_residual_fn fn, size_t p, size_t m, const double *x,
                           const double *lo, const double *hi, const ema_tire_fit_lm_config *cfg,
                           ema_error *err)
{
    if (!fn || !x || !cfg)
        return ema_fail(err, EMA_EINVAL, "Levenberg-Marquardt: NULL argument");
    if (p < 1 || p > EMA_TIRE_FIT_MAX_PAR)
        return ema_fail(err, EMA_EINVAL, "Levenberg-Marquardt: %zu parameters: expected 1..%d", p,
                        EMA_TIRE_FIT_MAX_PAR);
    if (m < p)
        return ema_fail(err, EMA_EINVAL,
                        "Levenberg-Marquardt: %zu residuals for %zu parameters: expected at least "
                        "as many residuals as parameters", m, p);
    if (cfg->max_iterations < 0 || !(cfg->rtol > 0) || !(cfg->xtol > 0) ||
        !(cfg->diff_step > 0) || !(cfg->rcond_min > 0))
        return ema_fail(err, EMA_EINVAL,
                        "Levenberg-Marquardt settings: expected max_iterations >= 0 and rtol, "
                        "xtol, diff_step, rcond_min > 0");
    for (size_t j = 0; j < p; j++) {
        if (!isfinite(x[j]))
            return ema_fail(err, EMA_EINVAL, "Levenberg-Marquardt: x[%zu] = %g: expected finite",
                            j, x[j]);
        if (lo && !(isfinite(lo[j]) && isfinite(hi[j]) && lo[j] < hi[j]))
            return ema_fail(err, EMA_EINVAL, "Levenberg-Marquardt: bounds of parameter %zu: "
                            "[%g, %g]: expected finite, lower < upper", j, lo[j], hi[j]);
    }
    return EMA_OK;
}

/* 1 where x sits on a bound and the descent direction -g points out of the box */
static void lm_held(const double *x, const double *g, const double *lo, const double *hi,
                    size_t p, int *held)
{
    for (size_t j = 0; j < p; j++) {
        held[j] = 0;
        if (!lo)
            continue;
        double tol = 1e-12 * (1.0 + fabs(x[j]));
        held[j] = (x[j] <= lo[j] + tol && g[j] > 0) || (x[j] >= hi[j] - tol && g[j] < 0);
    }
}

static ema_status lm_run(ema_tire_fit_residual_fn fn, void *ctx, size_t p, size_t m, double *x,
                         const double *lo, const double *hi, const ema_tire_fit_lm_config *cfg,
                         int max_iter, ema_tire_fit_lm_result *out, ema_error *err)
{
    ema_status st = lm_check(fn, p, m, x, lo, hi, cfg, err);
    if (st)
        return st;
    ema_tire_fit_lm_result res;
    memset(&res, 0, sizeof res);
    if (lo)
        for (size_t j = 0; j < p; j++)
            x[j] = fmin(fmax(x[j], lo[j]), hi[j]);
    size_t ma = m + p;
    double *r = ema_calloc(m, sizeof *r), *rn = ema_calloc(m, sizeof *rn);
    double *rp = ema_calloc(m, sizeof *rp), *rm = ema_calloc(m, sizeof *rm);
    double *J = ema_calloc(m * p, sizeof *J), *A = ema_calloc(ma * p, sizeof *A);
    double *b = ema_calloc(ma, sizeof *b);
    if (!r || !rn || !rp || !rm || !J || !A || !b) {
        st = ema_fail(err, EMA_ENOMEM, "Levenberg-Marquardt: out of memory");
        goto done;
    }
    if (fn(x, r, ctx) != 0) {
        st = ema_fail(err, EMA_EINVAL, "Levenberg-Marquardt: the model cannot be evaluated at "
                                       "the start point");
        goto done;
    }
    double rss = sumsq(r, m);
    double lambda = 1e-3;
    int it = 0, need_jac = 1, converged = 0;
    double D[EMA_TIRE_FIT_MAX_PAR], xn[EMA_TIRE_FIT_MAX_PAR], g[EMA_TIRE_FIT_MAX_PAR];
    int held[EMA_TIRE_FIT_MAX_PAR] = {0};
    size_t fi[EMA_TIRE_FIT_MAX_PAR], pf = p;
    while (it < max_iter && !converged && rss > 0.0) {
        if (need_jac) {
            if (jacobian(fn, ctx, p, m, x, r, cfg->diff_step, J, rp, rm) != 0) {
                st = ema_fail(err, EMA_ESINGULAR,
                              "Levenberg-Marquardt: the model cannot be evaluated around x");
                goto done;
            }
            for (size_t j = 0; j < p; j++) {
                double sj = sqrt(sumsq(&J[j * m], m));
                D[j] = sj > 0 ? sj : 1.0;
                g[j] = 0.0;
                for (size_t i = 0; i < m; i++)
                    g[j] += J[i + j * m] * r[i];
            }
            /* parameters on a bound whose descent leaves the box are held there */
            lm_held(x, g, lo, hi, p, held);
            pf = 0;
            for (size_t j = 0; j < p; j++)
                if (!held[j])
                    fi[pf++] = j;
            need_jac = 0;
            if (pf == 0) {
                converged = 1;
                break;
            }
        }
        /* step of the free parameters: least-squares solution of [J; sqrt(lambda) D] dx = [-r; 0] */
        size_t maf = m + pf;
        for (size_t k = 0; k < pf; k++) {
            size_t j = fi[k];
            for (size_t i = 0; i < m; i++)
                A[i + k * maf] = J[i + j * m];
            for (size_t l = 0; l < pf; l++)
                A[m + l + k * maf] = l == k ? sqrt(lambda) * D[j] : 0.0;
        }
        for (size_t i = 0; i < m; i++)
            b[i] = -r[i];
        for (size_t k = 0; k < pf; k++)
            b[m + k] = 0.0;
        lapack_int info = LAPACKE_dgels(LAPACK_COL_MAJOR, 'N', (lapack_int)maf, (lapack_int)pf, 1,
                                        A, (lapack_int)maf, b, (lapack_int)maf);
        if (info < 0) {
            st = ema_fail(err, EMA_EINTERNAL, "dgels: argument %d is invalid", (int)-info);
            goto done;
        }
        it++;
        if (info > 0) { /* rank-deficient damped system: damp more */
            lambda *= 10.0;
            continue;
        }
        memcpy(xn, x, p * sizeof *xn);
        for (size_t k = 0; k < pf; k++)
            xn[fi[k]] += b[k];
        if (lo) /* projected onto the box */
            for (size_t j = 0; j < p; j++)
                xn[j] = fmin(fmax(xn[j], lo[j]), hi[j]);
        double dnorm = 0.0, xnorm = sqrt(sumsq(x, p));
        for (size_t j = 0; j < p; j++)
            dnorm += (xn[j] - x[j]) * (xn[j] - x[j]);
        dnorm = sqrt(dnorm);
        double rss_n = fn(xn, rn, ctx) == 0 ? sumsq(rn, m) : HUGE_VAL;
        if (isfinite(rss_n) && rss_n < rss) {
            double drop = rss - rss_n;
            memcpy(x, xn, p * sizeof *x);
            memcpy(r, rn, m * sizeof *r);
            rss = rss_n;
            lambda = fmax(lambda / 3.0, 1e-15);
            need_jac = 1;
            if (drop <= cfg->rtol * rss || dnorm <= cfg->xtol * (1.0 + xnorm))
                converged = 1;
        } else {
            lambda *= 2.0;
            if (dnorm <= cfg->xtol * (1.0 + xnorm) || lambda > 1e20)
                converged = 1; /* no descent left at machine precision */
        }
    }
    res.rss = rss;
    res.iterations = it;
    if (jacobian(fn, ctx, p, m, x, r, cfg->diff_step, J, rp, rm) != 0) {
        st = ema_fail(err, EMA_ESINGULAR,
                      "Levenberg-Marquardt: the model cannot be evaluated around the solution");
        for (size_t j = 0; j < p; j++)
            res.std_error[j] = NAN;
        goto done;
    }
    for (size_t j = 0; j < p; j++) {
        g[j] = 0.0;
        for (size_t i = 0; i < m; i++)
            g[j] += J[i + j * m] * r[i];
    }
    lm_held(x, g, lo, hi, p, held);
    for (size_t j = 0; j < p; j++)
        res.at_bound[j] = held[j];
    st = lm_covariance(J, m, p, held, rss, cfg, &res, err);
done:
    if (out && (st == EMA_OK || st == EMA_ESINGULAR))
        *out = res;
    free(r), free(rn), free(rp), free(rm), free(J), free(A), free(b);
    return st;
}

ema_status ema_tire_fit_lm(ema_tire_fit_residual_fn residual, void *ctx, size_t n_par,
                           size_t m_res, double *x, const ema_tire_fit_lm_config *cfg,
                           ema_tire_fit_lm_result *res, ema_error *err)
{
    return lm_run(residual, ctx, n_par, m_res, x, NULL, NULL, cfg,
                  cfg ? cfg->max_iterations : 0, res, err);
}

ema_status ema_tire_fit_lm_bounded(ema_tire_fit_residual_fn residual, void *ctx, size_t n_par,
                                   size_t m_res, double *x, const double *lower,
                                   const double *upper, const ema_tire_fit_lm_config *cfg,
                                   ema_tire_fit_lm_result *res, ema_error *err)
{
    if (!lower || !upper)
        return ema_fail(err, EMA_EINVAL, "Levenberg-Marquardt: NULL bounds");
    return lm_run(residual, ctx, n_par, m_res, x, lower, upper, cfg,
                  cfg ? cfg->max_iterations : 0, res, err);
}

ema_status ema_tire_fit_lm_errors(ema_tire_fit_residual_fn residual, void *ctx, size_t n_par,
                                  size_t m_res, const double *x, const ema_tire_fit_lm_config *cfg,
                                  ema_tire_fit_lm_result *res, ema_error *err)
{
    double xc[EMA_TIRE_FIT_MAX_PAR];
    if (!x || n_par < 1 || n_par > EMA_TIRE_FIT_MAX_PAR)
        return lm_check(residual, n_par, m_res, x, NULL, NULL, cfg, err);
    memcpy(xc, x, n_par * sizeof *xc);
    return lm_run(residual, ctx, n_par, m_res, xc, NULL, NULL, cfg, 0, res, err);
}

/* ---- identification ---- */

static const struct {
    const char *name, *key, *unit;
} param_info[EMA_TIRE_FIT_N_PARAMS] = {
    {"EI", "bending_stiffness_n_m2", "N m^2"}, {"T", "tension_n", "N"},
    {"k1", "k1_n_per_m2", "N/m^2"},            {"k2", "k2_n_per_m2", "N/m^2"},
    {"m_t", "tread_mass_kg_per_m", "kg/m"},    {"m_s", "sidewall_mass_kg_per_m", "kg/m"},
};

const char *ema_tire_fit_param_name(int id)
{
    return id >= 0 && id < EMA_TIRE_FIT_N_PARAMS ? param_info[id].name : "?";
}

const char *ema_tire_fit_param_unit(int id)
{
    return id >= 0 && id < EMA_TIRE_FIT_N_PARAMS ? param_info[id].unit : "";
}

int ema_tire_fit_param_parse(const char *name, int *id)
{
    for (int i = 0; name && i < EMA_TIRE_FIT_N_PARAMS; i++)
        if (strcmp(name, param_info[i].name) == 0 || strcmp(name, param_info[i].key) == 0) {
            *id = i;
            return 0;
        }
    return -1;
}

static double *param_field(ema_tire_params *p, int id)
{
    switch (id) {
    case EMA_TIRE_FIT_EI: return &p->bending_stiffness_n_m2;
    case EMA_TIRE_FIT_T: return &p->tension_n;
    case EMA_TIRE_FIT_K1: return &p->k1_n_per_m2;
    case EMA_TIRE_FIT_K2: return &p->k2_n_per_m2;
    case EMA_TIRE_FIT_MT: return &p->tread_mass_kg_per_m;
    case EMA_TIRE_FIT_MS: return &p->sidewall_mass_kg_per_m;
    default: return NULL;
    }
}

double ema_tire_fit_param_get(const ema_tire_params *p, int id)
{
    double *f = param_field((ema_tire_params *)p, id);
    return f ? *f : NAN;
}

void ema_tire_fit_param_set(ema_tire_params *p, int id, double value)
{
    double *f = param_field(p, id);
    if (f)
        *f = value;
}

ema_tire_fit_config ema_tire_fit_config_default(void)
{
    ema_tire_fit_config c;
    memset(&c, 0, sizeof c);
    c.method = EMA_TIRE_FIT_METHOD_GA_LM;
    c.use_n_min = 3;
    c.use_n_max = 6;
    c.free_mask = EMA_TIRE_FIT_STIFFNESSES;
    c.search_factor = 100.0;
    c.ga = ema_tire_fit_ga_config_default();
    c.lm = ema_tire_fit_lm_config_default();
    return c;
}

/* The fitted modes and a working copy of the parameters; x are the logs of the free ones. */
typedef struct fit_ctx {
    ema_tire_params p;
    int n_free;
    int id[EMA_TIRE_FIT_N_PARAMS];
    size_t m;
    int *fam, *wn;
    double *f_meas, *r;
    int has_n[EMA_TIRE_MAX_N + 1];
    double f_n[EMA_TIRE_MAX_N + 1][2];
} fit_ctx;

static int fit_residual(const double *x, double *r, void *vctx)
{
    fit_ctx *c = vctx;
    for (int j = 0; j < c->n_free; j++)
        ema_tire_fit_param_set(&c->p, c->id[j], exp(x[j]));
    for (int n = 0; n <= EMA_TIRE_MAX_N; n++)
        if (c->has_n[n] && ema_tire_continuous(&c->p, n, c->f_n[n], NULL, NULL) != EMA_OK)
            return -1;
    for (size_t i = 0; i < c->m; i++) {
        r[i] = c->f_n[c->wn[i]][c->fam[i]] / c->f_meas[i] - 1.0;
        if (!isfinite(r[i]))
            return -1;
    }
    return 0;
}

static double fit_cost(const double *x, void *vctx)
{
    fit_ctx *c = vctx;
    if (fit_residual(x, c->r, c) != 0)
        return HUGE_VAL;
    return sumsq(c->r, c->m);
}

void ema_tire_fit_result_free(ema_tire_fit_result *res)
{
    if (!res)
        return;
    free(res->predicted_hz);
    free(res->predicted_std_hz);
    free(res->error_pct);
    free(res->used);
    free(res->history_best);
    free(res->history_mean);
    free(res);
}

static ema_status check_config(const ema_tire_fit_config *cfg, ema_error *err)
{
    if (cfg->method < EMA_TIRE_FIT_METHOD_GA || cfg->method > EMA_TIRE_FIT_METHOD_LM)
        return ema_fail(err, EMA_EINVAL, "method = %d: expected ga, ga+lm or lm",
                        (int)cfg->method);
    if (cfg->use_n_min < 0 || cfg->use_n_max < cfg->use_n_min || cfg->use_n_max > EMA_TIRE_MAX_N)
        return ema_fail(err, EMA_EINVAL, "use range %d-%d: expected 0 <= min <= max <= %d",
                        cfg->use_n_min, cfg->use_n_max, EMA_TIRE_MAX_N);
    if (cfg->free_mask == 0 || (cfg->free_mask >> EMA_TIRE_FIT_N_PARAMS) != 0)
        return ema_fail(err, EMA_EINVAL, "free parameters 0x%x: expected a non-empty set of EI, "
                        "T, k1, k2, m_t, m_s", cfg->free_mask);
    if (!(cfg->search_factor > 1.0) || !isfinite(cfg->search_factor))
        return ema_fail(err, EMA_EINVAL, "search_factor = %g: expected a finite number > 1",
                        cfg->search_factor);
    return EMA_OK;
}

/* Standard error of the model frequency of mode mm: sqrt(g^T C g), g the central-difference
 * derivative of the frequency with respect to the log of each free parameter, C their
 * covariance (p x p). NaN when C is not available. */
static double predicted_std(const ema_tire_params *p, const ema_tire_fit_result *res,
                            const ema_tire_measured_mode *mm, const double *cov, size_t np,
                            double h)
{
    double g[EMA_TIRE_FIT_MAX_PAR];
    for (size_t j = 0; j < np; j++) {
        ema_tire_params q = *p;
        int id = res->free_id[j];
        double v = ema_tire_fit_param_get(p, id), fp[2], fm[2];
        ema_tire_fit_param_set(&q, id, v * exp(h));
        if (ema_tire_continuous(&q, mm->n, fp, NULL, NULL) != EMA_OK)
            return NAN;
        ema_tire_fit_param_set(&q, id, v * exp(-h));
        if (ema_tire_continuous(&q, mm->n, fm, NULL, NULL) != EMA_OK)
            return NAN;
        g[j] = (fp[mm->family] - fm[mm->family]) / (2.0 * h);
    }
    double s = 0.0;
    for (size_t j = 0; j < np; j++)
        for (size_t l = 0; l < np; l++)
            s += g[j] * cov[j + l * np] * g[l];
    return s >= 0 ? sqrt(s) : NAN;
}

ema_status ema_tire_fit_identify(const ema_tire_measured *meas, const ema_tire_params *start,
                                 const ema_tire_fit_config *cfg, ema_tire_fit_result **out,
                                 ema_error *err)
{
    *out = NULL;
    if (!meas || !start || !cfg)
        return ema_fail(err, EMA_EINVAL, "identification: NULL argument");
    ema_status st = check_config(cfg, err);
    if (st)
        return st;
    if ((st = ema_tire_params_check(start, err))) {
        ema_error_prefix(err, "start parameters");
        return st;
    }
    fit_ctx c;
    memset(&c, 0, sizeof c);
    c.p = *start;
    double lo[EMA_TIRE_FIT_MAX_PAR], hi[EMA_TIRE_FIT_MAX_PAR], x[EMA_TIRE_FIT_MAX_PAR];
    for (int id = 0; id < EMA_TIRE_FIT_N_PARAMS; id++) {
        if (!(cfg->free_mask & (1u << id)))
            continue;
        double v = ema_tire_fit_param_get(start, id);
        double l = cfg->lower[id] > 0 ? cfg->lower[id] : v / cfg->search_factor;
        double h = cfg->upper[id] > 0 ? cfg->upper[id] : v * cfg->search_factor;
        if (!(l > 0 && isfinite(h) && l < h))
            return ema_fail(err, EMA_EINVAL,
                            "%s: search range [%g, %g] %s: expected 0 < lower < upper (a free "
                            "parameter needs a start value > 0 or explicit bounds)",
                            param_info[id].name, l, h, param_info[id].unit);
        if (cfg->method == EMA_TIRE_FIT_METHOD_LM && !(v > 0))
            return ema_fail(err, EMA_EINVAL, "%s = %g: Levenberg-Marquardt starts from the start "
                            "value: expected > 0", param_info[id].name, v);
        lo[c.n_free] = log(l);
        hi[c.n_free] = log(h);
        x[c.n_free] = v > 0 ? log(v) : 0.5 * (lo[c.n_free] + hi[c.n_free]);
        c.id[c.n_free++] = id;
    }
    size_t m = 0;
    for (size_t i = 0; i < meas->n_modes; i++) {
        const ema_tire_measured_mode *mm = &meas->modes[i];
        if ((mm->family == EMA_TIRE_FAMILY_SAME || mm->family == EMA_TIRE_FAMILY_OPPOSITE) &&
            mm->n >= cfg->use_n_min && mm->n <= cfg->use_n_max && mm->frequency_hz > 0)
            m++;
    }
    if (m == 0)
        return ema_fail(err, EMA_ENODATA, "no measured mode with %d <= n <= %d to identify from",
                        cfg->use_n_min, cfg->use_n_max);
    if (m < (size_t)c.n_free)
        return ema_fail(err, EMA_EINVAL, "%zu measured modes with %d <= n <= %d for %d free "
                        "parameters: expected at least as many modes as parameters", m,
                        cfg->use_n_min, cfg->use_n_max, c.n_free);
    ema_tire_fit_result *res = ema_calloc(1, sizeof *res);
    c.fam = ema_calloc(m, sizeof(int));
    c.wn = ema_calloc(m, sizeof(int));
    c.f_meas = ema_calloc(m, sizeof(double));
    c.r = ema_calloc(m, sizeof(double));
    size_t nm = meas->n_modes;
    int n_hist = cfg->method == EMA_TIRE_FIT_METHOD_LM ? 0 : cfg->ga.generations + 1;
    if (res) {
        res->predicted_hz = ema_calloc(nm ? nm : 1, sizeof(double));
        res->error_pct = ema_calloc(nm ? nm : 1, sizeof(double));
        res->predicted_std_hz = ema_calloc(nm ? nm : 1, sizeof(double));
        res->used = ema_calloc(nm ? nm : 1, sizeof(int));
        if (n_hist > 0) {
            res->history_best = ema_calloc((size_t)n_hist, sizeof(double));
            res->history_mean = ema_calloc((size_t)n_hist, sizeof(double));
        }
    }
    if (!res || !c.fam || !c.wn || !c.f_meas || !c.r || !res->predicted_hz || !res->error_pct ||
        !res->predicted_std_hz ||
        !res->used || (n_hist > 0 && (!res->history_best || !res->history_mean))) {
        st = ema_fail(err, EMA_ENOMEM, "identification: out of memory");
        goto done;
    }
    m = 0;
    for (size_t i = 0; i < nm; i++) {
        const ema_tire_measured_mode *mm = &meas->modes[i];
        if ((mm->family == EMA_TIRE_FAMILY_SAME || mm->family == EMA_TIRE_FAMILY_OPPOSITE) &&
            mm->n >= cfg->use_n_min && mm->n <= cfg->use_n_max && mm->frequency_hz > 0) {
            c.fam[m] = mm->family;
            c.wn[m] = mm->n;
            c.f_meas[m] = mm->frequency_hz;
            c.has_n[mm->n] = 1;
            res->used[i] = 1;
            m++;
        }
    }
    c.m = m;
    res->n_used = m;
    res->n_modes = nm;
    res->n_history = n_hist;
    res->objective_ga = NAN;
    size_t p = (size_t)c.n_free;

    if (cfg->method != EMA_TIRE_FIT_METHOD_LM) {
        double fb;
        if ((st = ema_tire_fit_ga(fit_cost, &c, p, lo, hi, &cfg->ga, x, &fb, res->history_best,
                                  res->history_mean, err)))
            goto done;
        res->objective_ga = fb;
    }
    ema_tire_fit_lm_result lmr;
    if (cfg->method == EMA_TIRE_FIT_METHOD_GA)
        st = ema_tire_fit_lm_errors(fit_residual, &c, p, m, x, &cfg->lm, &lmr, err);
    else
        st = ema_tire_fit_lm_bounded(fit_residual, &c, p, m, x, lo, hi, &cfg->lm, &lmr, err);
    if (st != EMA_OK && st != EMA_ESINGULAR)
        goto done;
    res->error_status = st;
    res->lm_iterations = lmr.iterations;
    res->condition_number = lmr.condition_number;
    res->n_free = c.n_free;
    res->params = *start;
    res->params.has_model = 1; /* the objective is the closed form of the continuous model */
    res->params.model_solver = EMA_TIRE_SOLVER_CONTINUOUS;
    res->params.model_segments = 0;
    for (int j = 0; j < c.n_free; j++) {
        double v = exp(x[j]);
        res->free_id[j] = c.id[j];
        res->value[j] = v;
        res->rel_std_error[j] = lmr.std_error[j];
        res->std_error[j] = v * lmr.std_error[j];
        res->at_bound[j] = lmr.at_bound[j];
        ema_tire_fit_param_set(&res->params, c.id[j], v);
        for (int l = 0; l < c.n_free; l++)
            res->correlation[j + l * c.n_free] =
                lmr.covariance[j + l * p] / (lmr.std_error[j] * lmr.std_error[l]);
    }
    /* damping from the table, when it has any */
    double zsum = 0.0;
    int zn = 0;
    for (size_t i = 0; i < nm; i++)
        if (isfinite(meas->modes[i].damping_ratio))
            zn++;
    if (zn > 0) {
        res->params.damping = EMA_TIRE_DAMPING_MODAL;
        for (int n = 0; n <= EMA_TIRE_MAX_N; n++)
            res->params.zeta_same[n] = res->params.zeta_opposite[n] = -1.0;
        zn = 0;
        for (size_t i = 0; i < nm; i++) {
            const ema_tire_measured_mode *mm = &meas->modes[i];
            double z = mm->damping_ratio;
            if (!isfinite(z) || z < 0 || z >= 1 || mm->n < 0 || mm->n > EMA_TIRE_MAX_N)
                continue;
            double *tab = mm->family == EMA_TIRE_FAMILY_SAME       ? res->params.zeta_same
                          : mm->family == EMA_TIRE_FAMILY_OPPOSITE ? res->params.zeta_opposite
                                                                   : NULL;
            if (tab && tab[mm->n] < 0)
                tab[mm->n] = z;
            zsum += z;
            zn++;
        }
        if (zn > 0)
            res->params.zeta0 = zsum / zn;
    }
    /* prediction of every measured mode */
    double obj = 0.0;
    for (size_t i = 0; i < nm; i++) {
        const ema_tire_measured_mode *mm = &meas->modes[i];
        double f[2];
        res->predicted_hz[i] = NAN;
        res->predicted_std_hz[i] = NAN;
        res->error_pct[i] = NAN;
        if ((mm->family != EMA_TIRE_FAMILY_SAME && mm->family != EMA_TIRE_FAMILY_OPPOSITE) ||
            mm->n < 0 || ema_tire_continuous(&res->params, mm->n, f, NULL, NULL) != EMA_OK)
            continue;
        res->predicted_hz[i] = f[mm->family];
        res->error_pct[i] = 100.0 * (f[mm->family] - mm->frequency_hz) / mm->frequency_hz;
        res->predicted_std_hz[i] = predicted_std(&res->params, res, mm, lmr.covariance, p,
                                                 cfg->lm.diff_step);
        if (res->used[i])
            obj += 1e-4 * res->error_pct[i] * res->error_pct[i];
    }
    res->objective = obj;
    if (res->error_status == EMA_ESINGULAR) {
        *out = res;
        res = NULL;
        st = EMA_ESINGULAR; /* detail set by the refinement */
        goto done;
    }
    if ((st = ema_tire_params_check(&res->params, err)))
        goto done;
    *out = res;
    res = NULL;
done:
    ema_tire_fit_result_free(res);
    free(c.fam), free(c.wn), free(c.f_meas), free(c.r);
    return st;
}

ema_status ema_tire_fit_history_write(const char *path, const ema_tire_fit_result *res,
                                      ema_error *err)
{
    if (!res || res->n_history <= 0 || !res->history_best || !res->history_mean)
        return ema_fail(err, EMA_ENODATA, "%s: no convergence history (the genetic algorithm did "
                        "not run)", path ? path : "history");
    ema_outfile of;
    ema_status st = ema_outfile_open(&of, path, err);
    if (st)
        return st;
    fprintf(of.fp, "generation,best_objective,mean_objective\n");
    for (int g = 0; g < res->n_history; g++) {
        fprintf(of.fp, "%d,", g);
        if (isfinite(res->history_best[g]))
            fprintf(of.fp, "%.10g", res->history_best[g]);
        fputc(',', of.fp);
        if (isfinite(res->history_mean[g]))
            fprintf(of.fp, "%.10g", res->history_mean[g]);
        fputc('\n', of.fp);
    }
    return ema_outfile_commit(&of, err);
}
