/* Diagnosis of the tire model: identify every candidate extension on measured modes, score and
 * rank them, name the cause only when it is decisive (docs/diagnosis.md). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ema/diagnose.h"
#include "ema/io.h"
#include "internal.h"
#include "json_util.h"
#include "tire_damping_private.h"
#include "tire_private.h"

#define NB 4 /* identified baseline stiffnesses */
static const int base_id[NB] = {EMA_TIRE_FIT_EI, EMA_TIRE_FIT_T, EMA_TIRE_FIT_K1,
                                EMA_TIRE_FIT_K2};
#define MAXM 256 /* modes */

void ema_diagnose_config_default(ema_diagnose_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    for (int e = 1; e < EMA_TIRE_EFFECT_COUNT; e++)
        cfg->effects |= 1u << e;
    ema_tire_params_default(&cfg->start);
    cfg->n_segments = 0;
    cfg->generations = 100;
    cfg->seed = 1;
    cfg->aicc_margin = -10.0;
    cfg->cv_ratio = 1.5;
    cfg->matter_sigma = 1.0;
    cfg->uncertainty_default = 1e-3;
    cfg->uncertainty_min = 1e-4;
    cfg->free_sidewall_mass = 1;
    cfg->procedure_n_min = 3;
    cfg->procedure_n_max = 6;
}

/* ---- the model of the measured table ---- */

typedef struct {
    ema_tire_params p;         /* working copy */
    int n_par;                 /* free parameters */
    int id[EMA_DIAGNOSE_MAX_FREE]; /* EMA_TIRE_FIT_* or EMA_DIAGNOSE_PARAM_EFFECT */
    int n_segments;
    size_t m;                  /* modes */
    const ema_tire_measured_mode *modes;
    const int *member;
    const double *u2;          /* identification variance of each mode, relative^2 */
    const unsigned char *use;  /* modes fitted (NULL: all) */
    double tau2;               /* model-error variance of the LM passes, relative^2 */
    long skip;                 /* mode left out (cross-validation), -1 none */
    double *pred;              /* m predicted frequencies */
} model_ctx;

static void set_x(model_ctx *c, const double *x)
{
    for (int j = 0; j < c->n_par; j++) {
        if (c->id[j] == EMA_DIAGNOSE_PARAM_EFFECT)
            ema_tire_effect_param_set(&c->p, exp(x[j]));
        else
            ema_tire_fit_param_set(&c->p, c->id[j], exp(x[j]));
    }
}

/* predictions of every mode at x; 0 or -1 */
static int predict(model_ctx *c, const double *x)
{
    set_x(c, x);
    double fc[EMA_TIRE_MAX_N + 1][2], fs[EMA_TIRE_MAX_N + 1][2];
    char done[EMA_TIRE_MAX_N + 1] = {0};
    if (c->p.effect == EMA_TIRE_EFFECT_SENSOR_MASS && c->m > 0) {
        /* one secular equation for every n: its spectrum is shared */
        int lo = c->modes[0].n, hi = lo;
        for (size_t i = 1; i < c->m; i++) {
            lo = c->modes[i].n < lo ? c->modes[i].n : lo;
            hi = c->modes[i].n > hi ? c->modes[i].n : hi;
        }
        if (ema_tire_effect_harmonics(&c->p, c->n_segments, lo, hi, fc + lo, fs + lo, NULL))
            return -1;
        memset(done + lo, 1, (size_t)(hi - lo + 1));
    }
    for (size_t i = 0; i < c->m; i++) {
        int n = c->modes[i].n, f = c->modes[i].family;
        if (!done[n]) {
            if (ema_tire_effect_harmonic(&c->p, c->n_segments, n, fc[n], fs[n], NULL))
                return -1;
            done[n] = 1;
        }
        double a = fc[n][f], b = fs[n][f];
        c->pred[i] = c->member[i] == 0 ? a : c->member[i] == 1 ? fmin(a, b) : fmax(a, b);
        if (!isfinite(c->pred[i]) || !(c->pred[i] > 0))
            return -1;
    }
    return 0;
}

static int fitted(const model_ctx *c, size_t i)
{
    return (long)i != c->skip && (!c->use || c->use[i]);
}

static size_t n_fitted(const model_ctx *c)
{
    size_t k = 0;
    for (size_t i = 0; i < c->m; i++)
        k += (size_t)fitted(c, i);
    return k;
}

/* relative errors of the fitted modes (r, n_fitted entries) */
static int rel_errors(model_ctx *c, const double *x, double *r, double *u2)
{
    if (predict(c, x))
        return -1;
    size_t k = 0;
    for (size_t i = 0; i < c->m; i++)
        if (fitted(c, i)) {
            u2[k] = c->u2[i];
            r[k++] = c->pred[i] / c->modes[i].frequency_hz - 1.0;
        }
    return 0;
}

/* residuals of the LM passes: relative errors over their total uncertainty */
static int residual(const double *x, double *r, void *vctx)
{
    model_ctx *c = vctx;
    double u2[MAXM];
    if (rel_errors(c, x, r, u2))
        return -1;
    size_t k = n_fitted(c);
    for (size_t i = 0; i < k; i++)
        r[i] /= sqrt(u2[i] + c->tau2);
    return 0;
}

/* -2 ln L of relative errors r with variances u2 + t (the constant m ln 2 pi left out) */
static double m2ll(const double *r, const double *u2, size_t k, double t)
{
    double s = 0.0;
    for (size_t i = 0; i < k; i++)
        s += log(u2[i] + t) + r[i] * r[i] / (u2[i] + t);
    return s;
}

/* The model-error variance tau^2 >= 0 that maximises the likelihood of r (u2 known): the root of
 * sum (u2 + t - r^2) / (u2 + t)^2 = 0, or 0 when the errors are within the uncertainties. */
static double profile_tau2(const double *r, const double *u2, size_t k)
{
    double g0 = 0.0, hi = 0.0;
    for (size_t i = 0; i < k; i++) {
        g0 += (u2[i] - r[i] * r[i]) / (u2[i] * u2[i]);
        hi = fmax(hi, r[i] * r[i]);
    }
    if (g0 >= 0.0 || !(hi > 0))
        return 0.0;
    double lo = 0.0;
    hi *= 2.0;
    for (int it = 0; it < 100 && hi - lo > 1e-6 * hi; it++) {
        double t = 0.5 * (lo + hi), g = 0.0;
        for (size_t i = 0; i < k; i++)
            g += (u2[i] + t - r[i] * r[i]) / ((u2[i] + t) * (u2[i] + t));
        if (g < 0)
            lo = t;
        else
            hi = t;
    }
    return 0.5 * (lo + hi);
}

/* the genetic algorithm's objective: -2 ln L with tau^2 at its best */
static double cost(const double *x, void *vctx)
{
    model_ctx *c = vctx;
    double r[MAXM], u2[MAXM];
    if (rel_errors(c, x, r, u2))
        return HUGE_VAL;
    size_t k = n_fitted(c);
    return m2ll(r, u2, k, profile_tau2(r, u2, k));
}

/* -2 ln L at x (tau^2 profiled, returned in *tau2); HUGE_VAL if not evaluable */
static double profiled(model_ctx *c, const double *x, double *tau2)
{
    double r[MAXM], u2[MAXM];
    if (rel_errors(c, x, r, u2))
        return HUGE_VAL;
    size_t k = n_fitted(c);
    *tau2 = profile_tau2(r, u2, k);
    return m2ll(r, u2, k, *tau2);
}

static ema_tire_fit_lm_config lm_config(int max_iter)
{
    ema_tire_fit_lm_config lm = ema_tire_fit_lm_config_default();
    lm.max_iterations = max_iter;
    return lm;
}

/* Bounded LM from x with tau^2 updated between passes until it settles; x, *tau2 and *res
 * receive the outcome. Returns the profiled -2 ln L, HUGE_VAL on failure. */
static double refine(model_ctx *c, double *x, const double *blo, const double *bhi,
                     double *tau2, ema_tire_fit_lm_result *res)
{
    ema_tire_fit_lm_config lm = lm_config(100);
    size_t np = (size_t)c->n_par, k = n_fitted(c);
    double t;
    if (!(profiled(c, x, &t) < HUGE_VAL))
        return HUGE_VAL;
    double best = HUGE_VAL;
    for (int pass = 0; pass < 5; pass++) {
        c->tau2 = t;
        ema_tire_fit_lm_result r;
        ema_status st = ema_tire_fit_lm_bounded(residual, c, np, k, x, blo, bhi, &lm, &r, NULL);
        if (st != EMA_OK && st != EMA_ESINGULAR)
            return HUGE_VAL;
        double tn, v = profiled(c, x, &tn);
        *res = r;
        *tau2 = c->tau2;
        best = v;
        if (fabs(tn - t) <= 1e-3 * (t + 1e-12) + 1e-14)
            break;
        t = tn;
    }
    return best;
}

/* Fit: GA over the box lo..hi, then the bounded LM (box blo..bhi) from the GA's best and from
 * each start in starts (n_starts x n_par); x, *tau2, *res receive the best. */
static ema_status fit(model_ctx *c, const double *lo, const double *hi, const double *blo,
                      const double *bhi, const double *starts, int n_starts,
                      const ema_diagnose_config *cfg, double *x, double *tau2,
                      ema_tire_fit_lm_result *res, ema_error *err)
{
    ema_tire_fit_ga_config ga = ema_tire_fit_ga_config_default();
    ga.generations = cfg->generations;
    ga.seed = cfg->seed;
    size_t np = (size_t)c->n_par;
    double xg[EMA_TIRE_FIT_MAX_PAR], fb = HUGE_VAL;
    ema_status st = ema_tire_fit_ga(cost, c, np, lo, hi, &ga, xg, NULL, NULL, NULL, err);
    if (st)
        return st;
    for (int s = -1; s < n_starts; s++) {
        double xs[EMA_TIRE_FIT_MAX_PAR], t = 0.0;
        memcpy(xs, s < 0 ? xg : starts + (size_t)s * np, np * sizeof *xs);
        ema_tire_fit_lm_result r;
        double v = refine(c, xs, blo, bhi, &t, &r);
        if (v < fb) {
            fb = v;
            memcpy(x, xs, np * sizeof *xs);
            *tau2 = t;
            *res = r;
        }
    }
    if (!(fb < HUGE_VAL))
        return ema_fail(err, EMA_ENOCONV, "no start of the refinement converged");
    return EMA_OK;
}

/* Scores of the fit x (tau^2, LM outcome res) into cd; the CV error unless no_cv. */
static ema_status score(model_ctx *c, const double *x, double tau2,
                        const ema_tire_fit_lm_result *res, const double *blo, const double *bhi,
                        ema_diagnose_candidate *cd, int no_cv, ema_error *err)
{
    size_t m = c->m, k = n_fitted(c);
    int np = c->n_par, kp = np + 1; /* tau counted */
    if (predict(c, x))
        return ema_fail(err, EMA_EINTERNAL, "model not evaluable at its own fit");
    double rss = 0.0, rss_fit = 0.0, mx = 0.0;
    cd->n_outside_5pct = 0;
    for (size_t i = 0; i < m; i++) {
        cd->predicted_hz[i] = c->pred[i];
        cd->error_pct[i] = 100.0 * (c->pred[i] / c->modes[i].frequency_hz - 1.0);
        double e2 = 1e-4 * cd->error_pct[i] * cd->error_pct[i];
        rss += e2;
        if (fitted(c, i))
            rss_fit += e2;
        mx = fmax(mx, fabs(cd->error_pct[i]));
        cd->n_outside_5pct += fabs(cd->error_pct[i]) > 5.0;
    }
    set_x(c, x);
    cd->params = c->p;
    cd->rss = rss;
    cd->rms_error_pct = 100.0 * sqrt(rss / (double)m);
    cd->fitted_rms_error_pct = 100.0 * sqrt(rss_fit / (double)k);
    cd->max_error_pct = mx;
    cd->n_params = np;
    cd->noise_pct = 100.0 * sqrt(tau2);
    double r[MAXM], u2[MAXM];
    rel_errors(c, x, r, u2);
    cd->m2loglik = m2ll(r, u2, k, tau2);
    cd->aicc = (double)k > kp + 1 ? cd->m2loglik + 2.0 * kp +
                                        2.0 * kp * (kp + 1.0) / ((double)k - kp - 1.0)
                                  : INFINITY;
    cd->bic = cd->m2loglik + kp * log((double)k);
    /* parameters and standard errors: the LM covariance is scaled by s^2 = chi^2 / (k - p);
     * with the uncertainties known, the scale is max(1, s^2) */
    double chi2 = 0.0;
    for (size_t i = 0; i < k; i++)
        chi2 += r[i] * r[i] / (u2[i] + tau2);
    int n_held = 0;
    for (int j = 0; j < np; j++)
        n_held += res->at_bound[j];
    double s2 = (double)k > np - n_held ? chi2 / ((double)k - (np - n_held)) : NAN;
    double scale = isfinite(s2) && s2 > 0 ? fmax(1.0, s2) / s2 : NAN;
    cd->n_free = np;
    cd->effect_at_bound = 0;
    for (int j = 0; j < np; j++) {
        double v = exp(x[j]);
        cd->free_id[j] = c->id[j];
        cd->value[j] = v;
        cd->at_bound[j] = res->at_bound[j] || x[j] <= blo[j] + 1e-9 || x[j] >= bhi[j] - 1e-9;
        cd->std_error[j] = cd->at_bound[j] ? NAN : v * res->std_error[j] * sqrt(scale);
        if (c->id[j] == EMA_DIAGNOSE_PARAM_EFFECT) {
            const ema_tire_effect_param_info *pi = ema_tire_effect_param(c->p.effect);
            cd->effect_value = v;
            cd->effect_rel_std = cd->std_error[j] / v;
            /* the end of the parameter's own range (mu = 1: all the mass spread) is a result */
            cd->effect_at_bound = cd->at_bound[j] && !(pi->upper_is_range && x[j] >= bhi[j] - 1e-9);
        }
    }
    cd->cv_rms_error_pct = NAN;
    if (no_cv)
        return EMA_OK;
    /* leave one mode out: refit the others by the bounded LM from x (tau^2 of the fit), predict
     * the one left out; the RMS weighs each mode by 1 / its identification variance */
    ema_tire_fit_lm_config lm = lm_config(60);
    double cv = 0.0, wsum = 0.0;
    c->tau2 = tau2;
    for (size_t i = 0; i < m; i++) {
        if (!fitted(c, i))
            continue;
        double xs[EMA_TIRE_FIT_MAX_PAR];
        memcpy(xs, x, (size_t)np * sizeof *xs);
        c->skip = (long)i;
        ema_tire_fit_lm_result rr;
        if (k - 1 >= (size_t)np)
            (void)ema_tire_fit_lm_bounded(residual, c, (size_t)np, k - 1, xs, blo, bhi, &lm, &rr,
                                          NULL);
        c->skip = -1;
        if (predict(c, xs))
            memcpy(xs, x, (size_t)np * sizeof *xs), predict(c, xs);
        double e = c->pred[i] / c->modes[i].frequency_hz - 1.0;
        cv += e * e / c->u2[i];
        wsum += 1.0 / c->u2[i];
    }
    cd->cv_rms_error_pct = 100.0 * sqrt(cv / wsum);
    predict(c, x);
    return EMA_OK;
}

static const char *fam_short(int f)
{
    return f == EMA_TIRE_FAMILY_SAME ? "same-direction" : "opposite-direction";
}

/* name of free parameter j of cd ("EI", ..., "m_s", the effect's symbol) */
static const char *par_name(const ema_diagnose_candidate *cd, int j)
{
    if (cd->free_id[j] == EMA_DIAGNOSE_PARAM_EFFECT) {
        const ema_tire_effect_param_info *pi = ema_tire_effect_param(cd->effect);
        return pi ? pi->symbol : "?";
    }
    return ema_tire_fit_param_name(cd->free_id[j]);
}

/* "EI = 34.1 +- 60.2 N m^2, T = ..." of cd's free parameters */
static void par_list(char *b, size_t cap, const ema_diagnose_candidate *cd)
{
    size_t len = 0;
    b[0] = '\0';
    for (int j = 0; j < cd->n_free && len < cap; j++) {
        const char *unit = cd->free_id[j] == EMA_DIAGNOSE_PARAM_EFFECT
                               ? ""
                               : ema_tire_fit_param_unit(cd->free_id[j]);
        const ema_tire_effect_param_info *pi = ema_tire_effect_param(cd->effect);
        int range_end = cd->free_id[j] == EMA_DIAGNOSE_PARAM_EFFECT && pi && pi->upper_is_range &&
                        cd->value[j] >= pi->upper * (1.0 - 1e-9);
        if (cd->at_bound[j])
            len += (size_t)snprintf(b + len, cap - len, "%s%s = %.4g%s%s (%s)", j ? ", " : "",
                                    par_name(cd, j), cd->value[j], unit[0] ? " " : "", unit,
                                    range_end ? "the end of its range" : "at a bound of its box");
        else
            len += (size_t)snprintf(b + len, cap - len, "%s%s = %.4g +- %.2g%s%s", j ? ", " : "",
                                    par_name(cd, j), cd->value[j], cd->std_error[j],
                                    unit[0] ? " " : "", unit);
    }
}

static void write_evidence(ema_diagnose_result *r)
{
    char *b = r->evidence;
    size_t cap = sizeof r->evidence, len = 0;
#define ADD(...)                                                                                   \
    do {                                                                                           \
        if (len < cap)                                                                             \
            len += (size_t)snprintf(b + len, cap - len, __VA_ARGS__);                              \
    } while (0)
    const ema_diagnose_candidate *base = &r->cand[0];
    /* the baseline's three largest misses */
    int worst[3] = {-1, -1, -1};
    for (size_t i = 0; i < r->n_modes; i++) {
        double e = fabs(base->error_pct[i]);
        for (int k = 0; k < 3; k++)
            if (worst[k] < 0 || e > fabs(base->error_pct[worst[k]])) {
                for (int l = 2; l > k; l--)
                    worst[l] = worst[l - 1];
                worst[k] = (int)i;
                break;
            }
    }
    int ms_free = 0;
    for (int j = 0; j < base->n_free; j++)
        ms_free |= base->free_id[j] == EMA_TIRE_FIT_MS;
    ADD("The paper's model (%d identified parameters: EI, T, k1, k2%s; m_t = %.4g kg/m is the "
        "scale) reproduces the %zu measured modes with an RMS error of %.2f %% and a largest "
        "error of %.2f %%; its largest misses are", base->n_free, ms_free ? " and m_s" : "",
        base->params.tread_mass_kg_per_m, r->n_modes, base->rms_error_pct, base->max_error_pct);
    for (int k = 0; k < 3 && worst[k] >= 0; k++) {
        const ema_tire_measured_mode *mm = &r->modes[worst[k]];
        ADD("%s the %s n = %d mode (%.2f Hz, %+.2f %%)", k ? (k == 2 ? " and" : ",") : "",
            fam_short(mm->family), mm->n, mm->frequency_hz, base->error_pct[worst[k]]);
    }
    ADD(". ");
    size_t n_stated = 0, n_alias = 0, n_edge = 0;
    for (size_t i = 0; i < r->n_modes; i++) {
        n_stated += r->uncertainty_source[i] == 1;
        n_alias += r->uncertainty_source[i] == 2;
        n_edge += r->uncertainty_source[i] == 3;
    }
    ADD("Each mode is weighed by its frequency uncertainty (%zu stated, %zu raised by aliasing, "
        "%zu at the band's edge, the others %.2g %%); the baseline's model error beyond them is "
        "%.2f %%. ", n_stated, n_alias, n_edge, 100.0 * r->cfg.uncertainty_default,
        base->noise_pct);
    for (int j = 0; j < base->n_free; j++)
        if (base->at_bound[j])
            ADD("In the baseline %s ends at a bound of its box (%.4g %s): not identified. ",
                par_name(base, j), base->value[j], ema_tire_fit_param_unit(base->free_id[j]));
    if (r->n_left_out)
        ADD("%zu mode(s) left out: classified three times into one family and n (twice for "
            "n = 0), or into a folded wavenumber that the model puts outside the band they were "
            "identified in. ", r->n_left_out);
    if (r->n_split)
        ADD("%zu doublet(s) are measured split, the most the %s n = %d (%.2f %%%s). ", r->n_split,
            "pair of", r->split_n, r->split_pct,
            isfinite(r->split_angle_deg) ? ", lower member heavier at its antinodes" : "");
    if (r->has_frf && r->frf.has_rim)
        ADD("The rim responds at %.1f dB relative to the tread%s. ", r->frf.rim_to_tread_db,
            r->frf.rim_to_tread_db < -40.0 ? " (noise level: the rim does not move)" : "");
    char pl[1024];
    if (r->best > 0) {
        const ema_diagnose_candidate *c = &r->cand[r->best];
        par_list(pl, sizeof pl, c);
        ADD("The cause named is %s (%s): the RMS error falls to %.2f %% (x%.1f better), the "
            "largest to %.2f %%, AICc by %.1f, the leave-one-mode-out error from %.2f %% to "
            "%.2f %%, and it moves a predicted frequency by %.1f times its uncertainty; ",
            ema_tire_effect_name(c->effect), pl, c->rms_error_pct,
            base->rms_error_pct / fmax(c->rms_error_pct, 1e-12), c->max_error_pct,
            c->aicc - base->aicc, base->cv_rms_error_pct, c->cv_rms_error_pct,
            c->max_shift_sigma);
        if (c->effect == EMA_TIRE_EFFECT_NONUNIFORMITY)
            ADD("the tread mass varies as %.3g cos(%d (theta - %.1f deg)); ",
                c->params.nonuniformity_amplitude, c->params.nonuniformity_order,
                c->params.nonuniformity_angle_deg);
        int fixed = -1;
        double gain = 0.0;
        for (size_t i = 0; i < r->n_modes; i++) {
            double g = fabs(base->error_pct[i]) - fabs(c->error_pct[i]);
            if (g > gain)
                gain = g, fixed = (int)i;
        }
        if (fixed >= 0)
            ADD("the largest correction is at the %s n = %d mode (%+.2f %% -> %+.2f %%). ",
                fam_short(r->modes[fixed].family), r->modes[fixed].n, base->error_pct[fixed],
                c->error_pct[fixed]);
        for (int j = 0; j < c->n_free; j++)
            if (c->at_bound[j] && !(c->free_id[j] == EMA_DIAGNOSE_PARAM_EFFECT))
                ADD("%s ends at a bound of its box: not identified. ", par_name(c, j));
        if (r->runner_up > 0 && r->runner_up != r->best)
            ADD("Next best: %s (AICc %+.1f relative to the baseline). ",
                ema_tire_effect_name(r->cand[r->runner_up].effect),
                r->cand[r->runner_up].aicc - base->aicc);
    } else {
        ADD("No candidate beats the baseline decisively (AICc lower by at least %.0f, a "
            "cross-validated error %.2g times lower, a predicted frequency moved by more than "
            "%.2g times its uncertainty, its parameter inside its box): the baseline explains the "
            "data", -r->cfg.aicc_margin, r->cfg.cv_ratio, r->cfg.matter_sigma);
        if (r->runner_up > 0) {
            const ema_diagnose_candidate *c = &r->cand[r->runner_up];
            ADD("; the best extension, %s, changes AICc by %+.1f, the cross-validated error "
                "from %.2f %% to %.2f %% and predicted frequencies by at most %.1f times their "
                "uncertainty%s%s. ", ema_tire_effect_name(c->effect), c->aicc - base->aicc,
                base->cv_rms_error_pct, c->cv_rms_error_pct, c->max_shift_sigma,
                c->effect_at_bound ? ", and its parameter ends at a bound of its box" : "",
                c->vetoed ? ", and is contradicted by the FRF evidence" : "");
        } else {
            ADD(". ");
        }
    }
    if (r->has_procedure) {
        const ema_diagnose_candidate *p0 = &r->procedure[0], *p1 = &r->procedure[1];
        ADD("The paper's procedure (identified from the %zu modes of n = %d..%d, every mode "
            "predicted): the baseline misses %zu mode(s) by more than 5 %% (largest %.2f %%), "
            "%s %zu (largest %.2f %%).", r->procedure_n_fitted, r->cfg.procedure_n_min,
            r->cfg.procedure_n_max, p0->n_outside_5pct, p0->max_error_pct,
            ema_tire_effect_name(p1->effect), p1->n_outside_5pct, p1->max_error_pct);
    }
#undef ADD
}

int ema_diagnose_check_wanted(const ema_diagnose_result *res)
{
    if (!res || res->best != 0 || res->runner_up <= 0)
        return 0;
    const ema_diagnose_candidate *c = &res->cand[res->runner_up];
    if (c->ok && c->aicc < res->cand[0].aicc && !ema_tire_effect_symmetric(c->effect))
        return 1;
    return res->cand[0].noise_pct > 0 ? 2 : 0;
}

static double cand_delta_aicc(const ema_diagnose_result *r, ema_tire_effect e)
{
    for (size_t k = 1; k < r->n_candidates; k++)
        if (r->cand[k].effect == e && r->cand[k].ok)
            return r->cand[k].aicc - r->cand[0].aicc;
    return NAN;
}

static void check_evidence(ema_diagnose_result *r)
{
    const ema_diagnose_check *c = &r->check;
    size_t len = strlen(r->evidence), cap = sizeof r->evidence;
    if (len + 1 >= cap)
        return;
    if (!c->ran) {
        snprintf(r->evidence + len, cap - len, " The modes were identified per wavenumber, which "
                 "assumes an axisymmetric tire, and %s; the whole-set check did not run: %s.",
                 c->reason == 1 ? "an extension that breaks the axisymmetry ranks first"
                                : "the baseline leaves a model error",
                 c->note);
        return;
    }
    char why[160];
    if (c->reason == 1)
        snprintf(why, sizeof why, "%s, which breaks the axisymmetry, ranked first (AICc %+.1f) "
                 "without being named", ema_tire_effect_name(c->effect), c->first_delta_aicc);
    else
        snprintf(why, sizeof why, "the baseline was kept with a model error beyond the modes' "
                 "uncertainties");
    snprintf(r->evidence + len, cap - len,
             " Per wavenumber (%zu modes) %s; the per-wavenumber identification assumes an "
             "axisymmetric tire, so the FRFs were identified again on the whole set: on its %zu "
             "modes the diagnosis names %s%s.", c->first_n_modes, why, c->whole_set_n_modes,
             ema_tire_effect_name(c->whole_set_best),
             c->adopted ? ", which breaks the axisymmetry: named, with the whole set's modes and "
                          "parameters"
                        : "; the per-wavenumber result stands");
}

void ema_diagnose_check_settle(ema_diagnose_result **res, ema_diagnose_result *ws)
{
    ema_diagnose_result *r = *res;
    ema_diagnose_check c;
    memset(&c, 0, sizeof c);
    c.ran = 1;
    c.reason = ema_diagnose_check_wanted(r);
    c.effect = r->cand[r->runner_up].effect;
    c.first_n_modes = r->n_modes;
    c.first_delta_aicc = r->cand[r->runner_up].aicc - r->cand[0].aicc;
    c.whole_set_n_modes = ws->n_modes;
    c.whole_set_best = ws->cand[ws->best].effect;
    c.whole_set_delta_aicc = cand_delta_aicc(ws, ws->best > 0 ? c.whole_set_best : c.effect);
    c.adopted = ws->best > 0 && !ema_tire_effect_symmetric(c.whole_set_best);
    if (c.adopted) {
        ema_diagnose_result_free(r);
        *res = r = ws;
    } else {
        ema_diagnose_result_free(ws);
    }
    r->check = c;
    check_evidence(r);
}

void ema_diagnose_check_failed(ema_diagnose_result *res, const char *why)
{
    memset(&res->check, 0, sizeof res->check);
    res->check.reason = ema_diagnose_check_wanted(res);
    res->check.effect = res->cand[res->runner_up].effect;
    res->check.first_n_modes = res->n_modes;
    res->check.first_delta_aicc = res->cand[res->runner_up].aicc - res->cand[0].aicc;
    res->check.whole_set_delta_aicc = NAN;
    ema_strlcpy(res->check.note, why ? why : "", sizeof res->check.note);
    check_evidence(res);
}

static void cand_free(ema_diagnose_candidate *cd)
{
    free(cd->predicted_hz);
    free(cd->error_pct);
    cd->predicted_hz = cd->error_pct = NULL;
}

static int cand_alloc(ema_diagnose_candidate *cd, size_t m)
{
    cd->predicted_hz = ema_calloc(m, sizeof(double));
    cd->error_pct = ema_calloc(m, sizeof(double));
    return cd->predicted_hz && cd->error_pct ? 0 : -1;
}

void ema_diagnose_result_free(ema_diagnose_result *res)
{
    if (!res)
        return;
    for (size_t j = 0; j < res->n_candidates && res->cand; j++)
        cand_free(&res->cand[j]);
    cand_free(&res->procedure[0]);
    cand_free(&res->procedure[1]);
    free(res->cand);
    ema_tire_damping_result_free(res->damping);
    free(res->modes);
    free(res->member);
    free(res->uncertainty_pct);
    free(res->uncertainty_source);
    free(res);
}

/* The box of a candidate's parameters: stiffnesses and m_s start / 30 .. start x 30, the effect
 * parameter its own box (ln values). */
#define BOX_FACTOR 30.0

/* Identify candidate `effect` into cd: free parameters (m_s when there are enough modes), the
 * genetic algorithm over the search box (the baseline: the whole box; an extension: base's
 * values / 3 .. x 3 within it, and the effect parameter's box), the bounded LM from its best
 * and from starts spread over the effect parameter's box. */
static ema_status fit_candidate(model_ctx *c, const ema_diagnose_config *cfg,
                                const ema_tire_params *start, ema_tire_effect effect,
                                const ema_diagnose_candidate *base, int no_cv, int fix_ms,
                                ema_diagnose_candidate *cd, ema_error *err)
{
    c->p = *start;
    c->p.effect = effect;
    c->skip = -1;
    size_t k = n_fitted(c);
    int np = 0;
    for (int j = 0; j < NB; j++)
        c->id[np++] = base_id[j];
    int ext = effect != EMA_TIRE_EFFECT_NONE;
    if (cfg->free_sidewall_mass && !fix_ms && k >= (size_t)(np + 1 + ext) + 3)
        c->id[np++] = EMA_TIRE_FIT_MS;
    if (ext)
        c->id[np++] = EMA_DIAGNOSE_PARAM_EFFECT;
    c->n_par = np;
    double lo[EMA_TIRE_FIT_MAX_PAR], hi[EMA_TIRE_FIT_MAX_PAR], blo[EMA_TIRE_FIT_MAX_PAR],
        bhi[EMA_TIRE_FIT_MAX_PAR], x0[EMA_TIRE_FIT_MAX_PAR];
    const ema_tire_effect_param_info *pi = ema_tire_effect_param(effect);
    for (int j = 0; j < np; j++) {
        if (c->id[j] == EMA_DIAGNOSE_PARAM_EFFECT) {
            blo[j] = lo[j] = log(pi->lower);
            bhi[j] = hi[j] = log(pi->upper);
            x0[j] = 0.5 * (lo[j] + hi[j]);
            continue;
        }
        double v = ema_tire_fit_param_get(start, c->id[j]);
        if (!(v > 0)) /* EI = 0 or T = 0 in the start: a box around a small value */
            v = c->id[j] == EMA_TIRE_FIT_EI ? 1.0 : 1e3;
        blo[j] = log(v / BOX_FACTOR);
        bhi[j] = log(v * BOX_FACTOR);
        double vb = base ? ema_tire_fit_param_get(&base->params, c->id[j]) : v;
        x0[j] = fmin(fmax(log(vb), blo[j]), bhi[j]);
        lo[j] = ext ? fmax(blo[j], x0[j] - log(3.0)) : blo[j];
        hi[j] = ext ? fmin(bhi[j], x0[j] + log(3.0)) : bhi[j];
    }
    enum { NS = 5 };
    double starts[NS * EMA_TIRE_FIT_MAX_PAR];
    int n_starts = ext ? NS : 1;
    for (int s = 0; s < n_starts; s++)
        for (int j = 0; j < np; j++)
            starts[s * np + j] = c->id[j] == EMA_DIAGNOSE_PARAM_EFFECT
                                     ? lo[j] + (hi[j] - lo[j]) * (s + 0.5) / NS
                                     : x0[j];
    double x[EMA_TIRE_FIT_MAX_PAR], tau2 = 0.0;
    ema_tire_fit_lm_result res;
    memset(&res, 0, sizeof res);
    cd->effect = effect;
    cd->effect_value = cd->effect_rel_std = NAN;
    ema_status st = fit(c, lo, hi, blo, bhi, starts, n_starts, cfg, x, &tau2, &res, err);
    if (st == EMA_OK)
        st = score(c, x, tau2, &res, blo, bhi, cd, no_cv, err);
    if (st == EMA_OK)
        cd->ok = 1;
    return st;
}

/* Raise the uncertainty of modes whose aliased wavenumbers have a mode within their half-power
 * bandwidth (by the baseline's model): N_t tread points see n, N_t - n, N_t + n, 2 N_t - n, ...
 * as one pattern, and the identified pole is a blend of the modes of that pattern within its
 * bandwidth, pulled by up to the farthest of them; the uncertainty becomes at least half that
 * distance. Returns the number of modes raised. */
static size_t alias_uncertainty(ema_diagnose_result *r, const ema_diagnose_candidate *base,
                                int n_segments, double *u2)
{
    size_t raised = 0;
    for (size_t i = 0; i < r->n_modes; i++) {
        const ema_tire_measured_mode *mm = &r->modes[i];
        int Nt = mm->n_tread_points, n = mm->n;
        if (Nt < 3)
            continue;
        double f = mm->frequency_hz;
        double zeta = isfinite(mm->damping_ratio) && mm->damping_ratio > 0 ? mm->damping_ratio
                                                                            : 0.02;
        double bw = 2.0 * zeta * f, dmax = 0.0;
        /* the model's error at this mode shifts its neighbours too */
        double shift = f / base->predicted_hz[i];
        for (int j = 1; j <= 4; j++)
            for (int sg = -1; sg <= 1; sg += 2) {
                int na = j * Nt + sg * n;
                if (na == n || na < 0 || (n_segments > 0 && na > n_segments / 2))
                    continue;
                double fa[2];
                ema_status st = n_segments > 0
                                    ? ema_tire_fd_harmonic(&base->params, n_segments, na, fa,
                                                           NULL, NULL)
                                    : ema_tire_continuous(&base->params, na, fa, NULL, NULL);
                if (st)
                    continue;
                for (int fam = 0; fam < 2; fam++) { /* one pattern, both families */
                    double d = fabs(fa[fam] * shift - f);
                    if (d < bw)
                        dmax = fmax(dmax, d);
                }
            }
        double u = 0.5 * dmax / f;
        if (u * u > u2[i]) {
            u2[i] = u * u;
            r->uncertainty_source[i] = 2;
            raised++;
        }
    }
    return raised;
}

static int named_ok(const ema_diagnose_result *r, const ema_diagnose_candidate *cd)
{
    const ema_diagnose_candidate *cb = &r->cand[0];
    return cd->ok && !cd->vetoed && !cd->effect_at_bound && cd->matters &&
           cd->aicc - cb->aicc <= r->cfg.aicc_margin &&
           cd->cv_rms_error_pct * r->cfg.cv_ratio <= cb->cv_rms_error_pct;
}

static void shifts(ema_diagnose_result *r, ema_diagnose_candidate *cd, const double *u2)
{
    const ema_diagnose_candidate *cb = &r->cand[0];
    cd->max_shift_sigma = 0.0;
    for (size_t i = 0; i < r->n_modes && cd != cb; i++)
        cd->max_shift_sigma =
            fmax(cd->max_shift_sigma, fabs(cd->predicted_hz[i] - cb->predicted_hz[i]) /
                                          (sqrt(u2[i]) * r->modes[i].frequency_hz));
    cd->matters = cd->max_shift_sigma > r->cfg.matter_sigma;
}

ema_status ema_diagnose_run(const ema_tire_measured *meas, const ema_diagnose_frf_evidence *frf,
                            const ema_diagnose_config *cfg, ema_diagnose_result **out,
                            ema_error *err)
{
    *out = NULL;
    if (!meas || !cfg)
        return ema_fail(err, EMA_EINVAL, "diagnosis: NULL argument");
    if (cfg->generations < 1 || !(cfg->aicc_margin < 0) || !(cfg->cv_ratio >= 1) ||
        !(cfg->matter_sigma > 0) || !(cfg->uncertainty_default > 0) ||
        !(cfg->uncertainty_default <= 0.1) || !(cfg->uncertainty_min > 0) ||
        !(cfg->uncertainty_min <= cfg->uncertainty_default) ||
        (cfg->n_segments != 0 && (cfg->n_segments < 3 ||
                                  cfg->n_segments > EMA_TIRE_MAX_SEGMENTS_DFT)))
        return ema_fail(err, EMA_EINVAL, "diagnosis settings: expected generations >= 1, "
                        "aicc_margin < 0, cv_ratio >= 1, matter_sigma > 0, 0 < uncertainty_min "
                        "<= uncertainty_default <= 0.1, n_segments 0 or 3..%d",
                        EMA_TIRE_MAX_SEGMENTS_DFT);
    ema_status st = ema_tire_params_check(&cfg->start, err);
    if (st) {
        ema_error_prefix(err, "start parameters");
        return st;
    }
    size_t m = 0;
#define USABLE(mm)                                                                                 \
    (((mm)->family == EMA_TIRE_FAMILY_SAME || (mm)->family == EMA_TIRE_FAMILY_OPPOSITE) &&         \
     (mm)->n >= 0 && (mm)->n <= EMA_TIRE_MAX_N && (mm)->frequency_hz > 0 &&                        \
     (cfg->n_segments == 0 || (mm)->n <= cfg->n_segments / 2))
    for (size_t i = 0; i < meas->n_modes; i++)
        m += USABLE(&meas->modes[i]);
    if (m < NB + 3 || m > MAXM)
        return ema_fail(err, EMA_ENODATA, "%zu usable measured modes: expected 7..%d (family, n "
                        "and frequency known)", m, MAXM);
    ema_diagnose_result *r = ema_calloc(1, sizeof *r);
    if (!r)
        return ema_fail(err, EMA_ENOMEM, "diagnosis: out of memory");
    r->cfg = *cfg;
    r->n_modes = m;
    r->modes = ema_calloc(m, sizeof *r->modes);
    r->member = ema_calloc(m, sizeof *r->member);
    r->uncertainty_pct = ema_calloc(m, sizeof *r->uncertainty_pct);
    r->uncertainty_source = ema_calloc(m, sizeof *r->uncertainty_source);
    r->split_angle_deg = NAN;
    int n_cand = 1;
    for (int e = 1; e < EMA_TIRE_EFFECT_COUNT; e++)
        n_cand += (cfg->effects >> e) & 1u;
    r->cand = ema_calloc((size_t)n_cand, sizeof *r->cand);
    double *pred = ema_calloc(m, sizeof *pred), *u2 = ema_calloc(m, sizeof *u2);
    unsigned char *use = ema_calloc(m, 1);
    if (!r->modes || !r->member || !r->uncertainty_pct || !r->uncertainty_source || !r->cand ||
        !pred || !u2 || !use) {
        st = ema_fail(err, EMA_ENOMEM, "diagnosis: out of memory");
        goto done;
    }
    r->n_candidates = (size_t)n_cand;
    for (int j = 0; j < n_cand; j++)
        if (cand_alloc(&r->cand[j], m)) {
            st = ema_fail(err, EMA_ENOMEM, "diagnosis: out of memory");
            goto done;
        }
    m = 0;
    for (size_t i = 0; i < meas->n_modes; i++)
        if (USABLE(&meas->modes[i]))
            r->modes[m++] = meas->modes[i];
#undef USABLE
    /* a (family, n) listed three times, or n = 0 listed twice, is not a doublet: those
     * classifications contradict one another (weak shapes of aliased poles whose family came out
     * wrong), and every one of them leaves */
    {
        size_t kept = 0;
        for (size_t i = 0; i < m; i++) {
            int count = 0;
            for (size_t j = 0; j < m; j++)
                count += r->modes[j].family == r->modes[i].family && r->modes[j].n == r->modes[i].n;
            if (count >= 3 || (count >= 2 && r->modes[i].n == 0))
                r->n_left_out++;
            else
                r->modes[kept++] = r->modes[i];
        }
        m = r->n_modes = kept;
        if (m < NB + 3) {
            st = ema_fail(err, EMA_ENODATA, "%zu usable measured modes: expected at least %d (a "
                          "(family, n) classified three times, or n = 0 twice, is left out)", m,
                          NB + 3);
            goto done;
        }
    }
    /* each mode's identification uncertainty (relative): stated, else the default, raised for a
     * mode whose resonance the identification band cuts (within two half-power half-widths of
     * an edge: the pole is fitted to one flank) */
    for (size_t i = 0; i < m; i++) {
        const ema_tire_measured_mode *mm = &r->modes[i];
        double s = mm->frequency_uncertainty_hz / mm->frequency_hz;
        r->uncertainty_source[i] = s > 0 && isfinite(s);
        double u = r->uncertainty_source[i] ? fmax(s, cfg->uncertainty_min)
                                            : cfg->uncertainty_default;
        if (!r->uncertainty_source[i] && mm->band_hz[1] > mm->band_hz[0]) {
            double f = mm->frequency_hz;
            double zeta = isfinite(mm->damping_ratio) && mm->damping_ratio > 0
                              ? mm->damping_ratio
                              : 0.02;
            double d = fmin(f - mm->band_hz[0], mm->band_hz[1] - f), h2 = 2.0 * zeta * f;
            double ue = d < h2 ? 0.25 * zeta * (1.0 - fmax(d, 0.0) / h2) : 0.0;
            if (ue > u) {
                u = ue;
                r->uncertainty_source[i] = 3;
            }
        }
        u2[i] = u * u;
    }
    /* split doublets: a (family, n) listed twice */
    double split_best = 0.0;
    for (size_t i = 0; i < m; i++)
        for (size_t j = i + 1; j < m; j++)
            if (r->modes[i].family == r->modes[j].family && r->modes[i].n == r->modes[j].n &&
                r->member[i] == 0 && r->member[j] == 0 && r->modes[i].n > 0) {
                int lo = r->modes[i].frequency_hz <= r->modes[j].frequency_hz;
                r->member[i] = lo ? 1 : 2;
                r->member[j] = lo ? 2 : 1;
                r->n_split++;
                double fl = fmin(r->modes[i].frequency_hz, r->modes[j].frequency_hz);
                double fh = fmax(r->modes[i].frequency_hz, r->modes[j].frequency_hz);
                double sp = 2.0 * (fh - fl) / (fh + fl);
                if (sp > split_best && 2 * r->modes[i].n <= EMA_TIRE_MAX_N) {
                    split_best = sp;
                    r->split_n = r->modes[i].n;
                    r->split_pct = 100.0 * sp;
                    /* the members' patterns are 90 / n apart; shapes projected on one pattern
                     * (both at the same angle) do not tell the orientation */
                    double a = r->modes[lo ? i : j].pattern_angle_deg;
                    double b = r->modes[lo ? j : i].pattern_angle_deg, q = 90.0 / r->split_n;
                    double dab = fmod(fabs(a - b), 2.0 * q);
                    r->split_angle_deg = isfinite(a) && isfinite(b) && fabs(dab - q) < 0.2 * q
                                             ? fmod(a, 2.0 * q)
                                             : NAN;
                }
            }
    if (frf) {
        r->has_frf = 1;
        r->frf = *frf;
    }
    model_ctx c;
    memset(&c, 0, sizeof c);
    c.n_segments = cfg->n_segments;
    c.m = m;
    c.modes = r->modes;
    c.member = r->member;
    c.u2 = u2;
    c.skip = -1;
    c.pred = pred;
    /* the start of every candidate; the nonuniformity's order and angle from the most split
     * doublet (a mass variation cos(k theta) splits n = k / 2 to first order, its lower member
     * heavier at its antinodes) */
    ema_tire_params start = cfg->start;
    if (r->split_n > 0) {
        start.nonuniformity_order = 2 * r->split_n;
        if (isfinite(r->split_angle_deg))
            start.nonuniformity_angle_deg = r->split_angle_deg;
    }

    /* baseline; then the uncertainty of aliased modes from it, and the baseline again */
    ema_diagnose_candidate *cb = &r->cand[0];
    if ((st = fit_candidate(&c, cfg, &start, EMA_TIRE_EFFECT_NONE, NULL, 1, 0, cb, err))) {
        ema_error_prefix(err, "baseline");
        goto done;
    }
    /* a mode given a folded wavenumber (n > N_t / 2: classified as N_t - n') that the model puts
     * outside the band the mode was identified in is not that wavenumber (a second pole of
     * harmonic n', such as a noise copy of a mode at the band's edge): it leaves */
    size_t kept = 0;
    for (size_t i = 0; i < m; i++) {
        const ema_tire_measured_mode *mm = &r->modes[i];
        int folded = mm->n_tread_points >= 3 && 2 * mm->n > mm->n_tread_points;
        double f = cb->predicted_hz[i];
        if (folded && mm->band_hz[1] > mm->band_hz[0] &&
            (f > mm->band_hz[1] || f < mm->band_hz[0]) && r->member[i] == 0) {
            r->n_left_out++;
            continue;
        }
        r->modes[kept] = r->modes[i];
        r->member[kept] = r->member[i];
        r->uncertainty_source[kept] = r->uncertainty_source[i];
        u2[kept] = u2[i];
        kept++;
    }
    if (kept < m) {
        m = kept;
        r->n_modes = c.m = m;
        if (m < NB + 3) {
            st = ema_fail(err, EMA_ENODATA, "%zu usable measured modes: expected at least %d",
                          m, NB + 3);
            goto done;
        }
        if ((st = fit_candidate(&c, cfg, &start, EMA_TIRE_EFFECT_NONE, NULL, 1, 0, cb, err))) {
            ema_error_prefix(err, "baseline");
            goto done;
        }
    }
    alias_uncertainty(r, cb, cfg->n_segments, u2);
    if ((st = fit_candidate(&c, cfg, &start, EMA_TIRE_EFFECT_NONE, NULL, 0, 0, cb, err))) {
        ema_error_prefix(err, "baseline");
        goto done;
    }
    for (size_t i = 0; i < m; i++)
        r->uncertainty_pct[i] = 100.0 * sqrt(u2[i]);

    int j = 1;
    for (int e = 1; e < EMA_TIRE_EFFECT_COUNT; e++) {
        if (!((cfg->effects >> e) & 1u))
            continue;
        ema_diagnose_candidate *cd = &r->cand[j++];
        ema_error e2;
        cd->ok = 0;
        if (fit_candidate(&c, cfg, &start, (ema_tire_effect)e, cb, 0, 0, cd, &e2) != EMA_OK) {
            cd->ok = 0; /* left out of the ranking */
            cd->effect = (ema_tire_effect)e;
            continue;
        }
        shifts(r, cd, u2);
        if (frf && frf->has_rim && cd->effect == EMA_TIRE_EFFECT_RIM_FLEXIBILITY &&
            frf->rim_to_tread_db < -40.0)
            cd->vetoed = 1;
    }
    /* a rim that responds above the noise (FRF evidence) contradicts every extension with a
     * fixed rim, provided the flexible rim itself passes the decision rule */
    if (frf && frf->has_rim && frf->rim_to_tread_db >= -40.0) {
        const ema_diagnose_candidate *rc = NULL;
        for (int k = 1; k < n_cand; k++)
            if (r->cand[k].effect == EMA_TIRE_EFFECT_RIM_FLEXIBILITY && r->cand[k].ok)
                rc = &r->cand[k];
        if (rc && named_ok(r, rc))
            for (int k = 1; k < n_cand; k++)
                if (r->cand[k].effect != EMA_TIRE_EFFECT_RIM_FLEXIBILITY)
                    r->cand[k].vetoed = 1;
    }
    /* ranking and decision */
    r->best = 0;
    r->runner_up = 0;
    for (int k = 1; k < n_cand; k++) {
        const ema_diagnose_candidate *cd = &r->cand[k];
        if (cd->ok && (r->runner_up == 0 || cd->aicc < r->cand[r->runner_up].aicc))
            r->runner_up = k;
    }
    for (int k = 1; k < n_cand; k++)
        if (named_ok(r, &r->cand[k]) && (r->best == 0 || r->cand[k].aicc < r->cand[r->best].aicc))
            r->best = k;

    /* the paper's procedure, extended: the baseline and the named extension (or the best one)
     * from the modes of n_min <= n <= n_max, every mode predicted */
    int pk = r->best > 0 ? r->best : r->runner_up;
    size_t nu = 0;
    for (size_t i = 0; i < m; i++) {
        use[i] = r->modes[i].n >= cfg->procedure_n_min && r->modes[i].n <= cfg->procedure_n_max;
        nu += use[i];
    }
    if (cfg->procedure_n_max >= cfg->procedure_n_min && nu >= NB + 3 && pk > 0) {
        c.use = use;
        r->procedure_n_fitted = nu;
        ema_error e2;
        if (cand_alloc(&r->procedure[0], m) || cand_alloc(&r->procedure[1], m)) {
            st = ema_fail(err, EMA_ENOMEM, "diagnosis: out of memory");
            goto done;
        }
        /* the masses as the paper takes them, known: m_s at the value the candidate
         * identified from every mode, the stiffnesses and the effect parameter from the range */
        ema_tire_params s0 = start, s1 = start;
        s0.sidewall_mass_kg_per_m = cb->params.sidewall_mass_kg_per_m;
        s1.sidewall_mass_kg_per_m = r->cand[pk].params.sidewall_mass_kg_per_m;
        if (fit_candidate(&c, cfg, &s0, EMA_TIRE_EFFECT_NONE, NULL, 1, 1, &r->procedure[0],
                          &e2) == EMA_OK &&
            fit_candidate(&c, cfg, &s1, r->cand[pk].effect, &r->procedure[0], 1, 1,
                          &r->procedure[1], &e2) == EMA_OK)
            r->has_procedure = 1;
        c.use = NULL;
    }
    write_evidence(r);
    /* damping, with the strain energies of the model named */
    ema_tire_damping_config dc;
    ema_tire_damping_config_default(&dc);
    dc.n_segments = cfg->n_segments;
    ema_tire_measured dm = {m, r->modes};
    ema_error de;
    ema_error_clear(&de);
    st = ema_tire_damping_fit(&dm, &r->cand[r->best].params, &dc, &r->damping, &de);
    if (st == EMA_ENOMEM) {
        st = ema_fail(err, st, "damping: %s", ema_error_detail(&de));
        goto done;
    }
    if (st)
        snprintf(r->damping_note, sizeof r->damping_note, "%s",
                 st == EMA_ENODATA ? "fewer than 3 measured modes with a damping ratio: no "
                                     "damping law fitted"
                                   : ema_error_detail(&de));
    st = EMA_OK;
    *out = r;
    r = NULL;
done:
    free(pred);
    free(u2);
    free(use);
    ema_diagnose_result_free(r);
    return st;
}

/* ---- FRF evidence ---- */

static int part_is(const ema_frf_set *set, int node, const char *part, int lo, int hi)
{
    const ema_point *pt = ema_frf_set_point(set, node);
    if (pt && pt->part[0])
        return strcmp(pt->part, part) == 0;
    return node >= lo && node <= hi;
}

ema_status ema_diagnose_frf_evidence_compute(const ema_frf_set *set,
                                             const ema_tire_measured *meas,
                                             ema_diagnose_frf_evidence *ev, ema_error *err)
{
    memset(ev, 0, sizeof *ev);
    double tread = 0.0, rim = 0.0;
    long drive = -1;
    for (size_t q = 0; q < set->n_frf; q++) {
        int node = set->resp_node[q];
        int is_r = part_is(set, node, "rim", 201, 201) || node == 2001;
        int is_t = !is_r && part_is(set, node, "tread", 1, 999);
        if (!is_t && !is_r)
            continue;
        double s = 0.0;
        for (size_t k = 0; k < set->n_freq; k++) {
            double complex h = set->h[k + q * set->n_freq];
            s += creal(h) * creal(h) + cimag(h) * cimag(h);
        }
        if (is_t) {
            tread += s;
            if (drive < 0 || set->ref_node[q] == node)
                drive = (long)q;
        } else {
            rim += s;
            ev->has_rim = 1;
        }
    }
    if (drive < 0)
        return ema_fail(err, EMA_ENODATA, "FRFs: no tread response");
    if (ev->has_rim)
        ev->rim_to_tread_db = 10.0 * log10(fmax(rim, 1e-300) / fmax(tread, 1e-300));
    /* resonance levels and anti-resonances of the driving-point-most tread FRF */
    const double complex *h = set->h + (size_t)drive * set->n_freq;
    double f_end = set->f0_hz + set->df_hz * (double)(set->n_freq - 1);
    ev->tread_peak_db[0] = -INFINITY;
    ev->tread_peak_db[1] = INFINITY;
    double fr[256];
    size_t nr = 0;
    for (size_t i = 0; meas && i < meas->n_modes && nr < 256; i++) {
        double f = meas->modes[i].frequency_hz;
        if (!(f >= set->f0_hz && f <= f_end))
            continue;
        size_t k = (size_t)lround((f - set->f0_hz) / set->df_hz);
        double db = 20.0 * log10(fmax(cabs(h[k]), 1e-300));
        ev->tread_peak_db[0] = fmax(ev->tread_peak_db[0], db);
        ev->tread_peak_db[1] = fmin(ev->tread_peak_db[1], db);
        fr[nr++] = f;
    }
    ev->n_resonances = nr;
    for (size_t a = 0; a < nr; a++) /* sort */
        for (size_t b = a + 1; b < nr; b++)
            if (fr[b] < fr[a]) {
                double t = fr[a];
                fr[a] = fr[b];
                fr[b] = t;
            }
    for (size_t a = 0; a + 1 < nr && ev->n_antiresonances < 64; a++) {
        size_t k0 = (size_t)lround((fr[a] - set->f0_hz) / set->df_hz);
        size_t k1 = (size_t)lround((fr[a + 1] - set->f0_hz) / set->df_hz);
        if (k1 <= k0 + 2)
            continue;
        size_t kb = k0 + 1;
        for (size_t k = k0 + 1; k < k1; k++)
            if (cabs(h[k]) < cabs(h[kb]))
                kb = k;
        if (kb > k0 + 1 && kb + 1 < k1 && cabs(h[kb]) < 0.5 * fmin(cabs(h[k0]), cabs(h[k1])))
            ev->antiresonance_hz[ev->n_antiresonances++] = set->f0_hz + set->df_hz * (double)kb;
    }
    return EMA_OK;
}

/* ---- measured modes from identified shapes ---- */

/* Mode k of set: 1 if it is a rim mode; *mm its modal mass with the masses of p (NaN when not
 * computable: no p, shapes not mass-normalised, no sidewall ratio) (diagnose.h) */
static int rim_mode(const ema_mode_set *set, size_t k, const ema_tire_params *p, double *mm)
{
    *mm = NAN;
    ema_tire_classification c;
    if (ema_tire_mode_classify(set, k, 0, &c, NULL) != EMA_OK || c.n < 0)
        return 0;
    double tread2 = 0.0, rim = 0.0;
    for (size_t j = 0; j < set->n_dof; j++) {
        int dir = set->dof_dir[j];
        const ema_point *pt = ema_mode_set_point(set, set->dof_node[j]);
        if ((dir != EMA_DIR_RADIAL && dir != -EMA_DIR_RADIAL) || !pt)
            continue;
        double a = cabs(set->modes[k].shape[j]);
        if (strcmp(pt->part, "tread") == 0 && isfinite(pt->angle_deg))
            tread2 += a * a;
        else if (strcmp(pt->part, "rim") == 0)
            rim = fmax(rim, a);
    }
    /* amplitude of the dominant harmonic: its share of the mean square, times 2 for n > 0 */
    double amp = sqrt((c.n == 0 ? 1.0 : 2.0) * c.harmonic_fraction * tread2 / c.n_tread);
    if (rim > amp)
        return 1;
    if (p && strcmp(set->scaling, "mass-normalised") == 0 && isfinite(c.sidewall_ratio)) {
        double v = amp * c.sidewall_ratio;
        *mm = (c.n == 0 ? 2.0 : 1.0) * M_PI * p->belt_radius_m *
              (p->tread_mass_kg_per_m * amp * amp + p->sidewall_mass_kg_per_m * v * v);
    }
    return 0;
}

ema_status ema_diagnose_measured_from_modes(const ema_mode_set *set, const ema_tire_params *p,
                                            ema_tire_measured **out, size_t *n_left,
                                            ema_error *err)
{
    if (n_left)
        *n_left = 0;
    ema_status st = ema_tire_measured_from_modes(set, out, err);
    if (st)
        return st;
    ema_tire_measured *m = *out;
    size_t nm = m->n_modes;
    double *mass = ema_calloc(nm ? nm : 1, sizeof *mass);
    int *rim = ema_calloc(nm ? nm : 1, sizeof *rim);
    if (!mass || !rim) {
        free(mass), free(rim);
        ema_tire_measured_free(m);
        *out = NULL;
        return ema_fail(err, EMA_ENOMEM, "measured modes: out of memory");
    }
    for (size_t i = 0; i < nm; i++) {
        mass[i] = NAN;
        for (size_t k = 0; k < set->n_modes; k++)
            if (set->modes[k].index == m->modes[i].order) {
                rim[i] = rim_mode(set, k, p, &mass[i]);
                break;
            }
    }
    size_t keep = 0, left = 0;
    for (size_t i = 0; i < nm; i++) {
        int out_ = rim[i];
        if (!out_ && isfinite(mass[i]) && !(mass[i] >= 0.5 && mass[i] <= 2.0))
            out_ = 1;
        if (out_)
            left++;
        else
            m->modes[keep++] = m->modes[i];
    }
    free(mass), free(rim);
    m->n_modes = keep;
    if (n_left)
        *n_left = left;
    if (keep == 0) {
        ema_tire_measured_free(m);
        *out = NULL;
        return ema_fail(err, EMA_ENODATA, "every classified mode is a rim mode or has a modal "
                        "mass far from the model's");
    }
    return EMA_OK;
}

/* ---- output ---- */

static json_t *jnum(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

static const ema_diagnose_candidate *best_of(const ema_diagnose_result *r)
{
    return &r->cand[r->best > 0 ? r->best : (r->runner_up > 0 ? r->runner_up : 0)];
}

static const char *uncertainty_source_name(int s)
{
    return s == 1 ? "stated" : s == 2 ? "aliased" : s == 3 ? "band-edge" : "default";
}

/* One candidate: fit figures, the identified parameter set and, with the baseline b, the
 * comparison. */
static json_t *cand_json(const ema_diagnose_candidate *c, const ema_diagnose_candidate *b)
{
    json_t *o = json_object(), *pp = json_object(), *fr = json_array(), *se = json_object(),
           *ab = json_array(), *fx = json_object();
    json_object_set_new(o, "name", json_string(ema_tire_effect_name(c->effect)));
    json_object_set_new(o, "fitted", json_boolean(c->ok));
    json_object_set_new(o, "n_params", json_integer(c->n_params));
    json_object_set_new(o, "rms_error_pct", jnum(c->ok ? c->rms_error_pct : NAN));
    json_object_set_new(o, "max_error_pct", jnum(c->ok ? c->max_error_pct : NAN));
    json_object_set_new(o, "aicc", jnum(c->ok ? c->aicc : NAN));
    json_object_set_new(o, "bic", jnum(c->ok ? c->bic : NAN));
    json_object_set_new(o, "cv_rms_error_pct", jnum(c->ok ? c->cv_rms_error_pct : NAN));
    json_object_set_new(o, "delta_aicc", jnum(c->ok && b ? c->aicc - b->aicc : NAN));
    json_object_set_new(o, "vetoed_by_frf", json_boolean(c->vetoed));
    if (c->ok) {
        for (int j = 0; j < NB; j++)
            json_object_set_new(pp, ema_tire_fit_param_name(base_id[j]),
                                jnum(ema_tire_fit_param_get(&c->params, base_id[j])));
        const ema_tire_effect_param_info *pi = ema_tire_effect_param(c->effect);
        if (pi) {
            json_object_set_new(pp, pi->symbol, jnum(c->effect_value));
            json_object_set_new(o, "effect_param_key", json_string(pi->key));
            json_object_set_new(o, "effect_param_rel_std", jnum(c->effect_rel_std));
            json_object_set_new(o, "effect_at_bound", json_boolean(c->effect_at_bound));
        }
        json_object_set_new(pp, "m_s", jnum(c->params.sidewall_mass_kg_per_m));
        json_object_set_new(pp, "m_t", jnum(c->params.tread_mass_kg_per_m));
        int ms_free = 0;
        for (int j = 0; j < c->n_free; j++) {
            json_array_append_new(fr, json_string(par_name(c, j)));
            json_object_set_new(se, par_name(c, j), jnum(c->std_error[j]));
            if (c->at_bound[j])
                json_array_append_new(ab, json_string(par_name(c, j)));
            ms_free |= c->free_id[j] == EMA_TIRE_FIT_MS;
        }
        json_object_set_new(fx, "m_t", jnum(c->params.tread_mass_kg_per_m));
        if (!ms_free)
            json_object_set_new(fx, "m_s", jnum(c->params.sidewall_mass_kg_per_m));
        if (c->effect == EMA_TIRE_EFFECT_NONUNIFORMITY) {
            json_object_set_new(pp, "nonuniformity_order",
                                json_integer(c->params.nonuniformity_order));
            json_object_set_new(pp, "nonuniformity_angle_deg",
                                jnum(c->params.nonuniformity_angle_deg));
        }
        json_object_set_new(o, "noise_pct", jnum(c->noise_pct));
        json_object_set_new(o, "minus2_log_likelihood", jnum(c->m2loglik));
        json_object_set_new(o, "max_shift_sigma", jnum(c->max_shift_sigma));
        json_object_set_new(o, "matters", json_boolean(c->matters));
        json_object_set_new(o, "fitted_rms_error_pct", jnum(c->fitted_rms_error_pct));
        json_object_set_new(o, "n_outside_5pct", json_integer((json_int_t)c->n_outside_5pct));
    }
    json_object_set_new(o, "params", pp);
    json_object_set_new(o, "free", fr);
    json_object_set_new(o, "std_errors", se);
    json_object_set_new(o, "at_bound", ab);
    json_object_set_new(o, "fixed", fx);
    return o;
}

ema_status ema_diagnose_write_json(const char *path, const ema_diagnose_result *r,
                                   ema_error *err)
{
    json_t *root = json_object(), *cands = json_array(), *modes = json_array();
    if (!root || !cands || !modes) {
        json_decref(root), json_decref(cands), json_decref(modes);
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    }
    const ema_diagnose_candidate *b = &r->cand[0], *w = &r->cand[r->best];
    json_object_set_new(root, "format", json_string("ema-diagnosis-1"));
    json_object_set_new(root, "best", json_string(ema_tire_effect_name(w->effect)));
    json_t *jb = json_object();
    json_object_set_new(jb, "rms_error_pct", jnum(b->rms_error_pct));
    json_object_set_new(jb, "max_error_pct", jnum(b->max_error_pct));
    json_object_set_new(jb, "aicc", jnum(b->aicc));
    json_object_set_new(jb, "bic", jnum(b->bic));
    json_object_set_new(jb, "cv_rms_error_pct", jnum(b->cv_rms_error_pct));
    json_object_set_new(jb, "n_params", json_integer(b->n_params));
    json_object_set_new(jb, "noise_pct", jnum(b->noise_pct));
    json_object_set_new(root, "baseline", jb);
    for (size_t k = 0; k < r->n_candidates; k++)
        json_array_append_new(cands, cand_json(&r->cand[k], b));
    json_object_set_new(root, "candidates", cands);
    const ema_diagnose_candidate *g = best_of(r);
    json_t *jg = json_object();
    json_object_set_new(jg, "candidate", json_string(ema_tire_effect_name(w->effect)));
    json_object_set_new(jg, "rms_error_ratio",
                        jnum(b->rms_error_pct / fmax(w->rms_error_pct, 1e-300)));
    json_object_set_new(jg, "max_error_pct_before", jnum(b->max_error_pct));
    json_object_set_new(jg, "max_error_pct_after", jnum(w->max_error_pct));
    json_object_set_new(jg, "delta_aicc", jnum(w->aicc - b->aicc));
    json_object_set_new(root, "gain", jg);
    if (g != w) {
        json_t *jr = json_object();
        json_object_set_new(jr, "name", json_string(ema_tire_effect_name(g->effect)));
        json_object_set_new(jr, "rms_error_ratio",
                            jnum(b->rms_error_pct / fmax(g->rms_error_pct, 1e-300)));
        json_object_set_new(jr, "delta_aicc", jnum(g->aicc - b->aicc));
        json_object_set_new(jr, "max_shift_sigma", jnum(g->max_shift_sigma));
        json_object_set_new(root, "best_extension_not_named", jr);
    }
    json_object_set_new(root, "evidence", json_string(r->evidence));
    json_t *th = json_object();
    json_object_set_new(th, "delta_aicc_max", json_real(r->cfg.aicc_margin));
    json_object_set_new(th, "cv_ratio_min", json_real(r->cfg.cv_ratio));
    json_object_set_new(th, "matter_sigma", json_real(r->cfg.matter_sigma));
    json_object_set_new(root, "decision_threshold", th);
    json_t *ju = json_object();
    json_object_set_new(ju, "default_pct", json_real(100.0 * r->cfg.uncertainty_default));
    json_object_set_new(ju, "min_pct", json_real(100.0 * r->cfg.uncertainty_min));
    json_object_set_new(root, "uncertainty", ju);
    for (size_t i = 0; i < r->n_modes; i++) {
        const ema_tire_measured_mode *mm = &r->modes[i];
        json_t *o = json_object();
        json_object_set_new(o, "order", json_integer(mm->order));
        json_object_set_new(o, "family", json_string(fam_short(mm->family)));
        json_object_set_new(o, "n", json_integer(mm->n));
        json_object_set_new(o, "member", json_string(r->member[i] == 0   ? "single"
                                                     : r->member[i] == 1 ? "lower"
                                                                         : "upper"));
        json_object_set_new(o, "measured_hz", jnum(mm->frequency_hz));
        json_object_set_new(o, "uncertainty_pct", jnum(r->uncertainty_pct[i]));
        json_object_set_new(o, "uncertainty_source",
                            json_string(uncertainty_source_name(r->uncertainty_source[i])));
        json_object_set_new(o, "baseline_hz", jnum(b->predicted_hz[i]));
        json_object_set_new(o, "baseline_error_pct", jnum(b->error_pct[i]));
        json_object_set_new(o, "extension", json_string(ema_tire_effect_name(g->effect)));
        json_object_set_new(o, "extension_hz", jnum(g->predicted_hz[i]));
        json_object_set_new(o, "extension_error_pct", jnum(g->error_pct[i]));
        json_array_append_new(modes, o);
    }
    json_object_set_new(root, "modes", modes);
    if (r->has_frf) {
        json_t *f = json_object();
        json_object_set_new(f, "has_rim", json_boolean(r->frf.has_rim));
        if (r->frf.has_rim)
            json_object_set_new(f, "rim_to_tread_db", jnum(r->frf.rim_to_tread_db));
        json_object_set_new(f, "n_resonances", json_integer((json_int_t)r->frf.n_resonances));
        json_object_set_new(f, "tread_resonance_db_max", jnum(r->frf.tread_peak_db[0]));
        json_object_set_new(f, "tread_resonance_db_min", jnum(r->frf.tread_peak_db[1]));
        json_t *a = json_array();
        for (size_t k = 0; k < r->frf.n_antiresonances; k++)
            json_array_append_new(a, json_real(r->frf.antiresonance_hz[k]));
        json_object_set_new(f, "antiresonances_hz", a);
        json_object_set_new(root, "frf_evidence", f);
    }
    json_object_set_new(root, "n_split_doublets", json_integer((json_int_t)r->n_split));
    json_object_set_new(root, "n_left_out", json_integer((json_int_t)r->n_left_out));
    if (r->n_split) {
        json_t *sd = json_object();
        json_object_set_new(sd, "n", json_integer(r->split_n));
        json_object_set_new(sd, "split_pct", jnum(r->split_pct));
        json_object_set_new(sd, "lower_member_angle_deg", jnum(r->split_angle_deg));
        json_object_set_new(root, "most_split_doublet", sd);
    }
    if (r->has_procedure) {
        json_t *pr = json_object(), *pc = json_array(), *pm = json_array();
        json_object_set_new(pr, "n_min", json_integer(r->cfg.procedure_n_min));
        json_object_set_new(pr, "n_max", json_integer(r->cfg.procedure_n_max));
        json_object_set_new(pr, "n_fitted", json_integer((json_int_t)r->procedure_n_fitted));
        for (int k = 0; k < 2; k++)
            json_array_append_new(pc, cand_json(&r->procedure[k], &r->procedure[0]));
        for (size_t i = 0; i < r->n_modes; i++) {
            const ema_tire_measured_mode *mm = &r->modes[i];
            json_t *o = json_object();
            json_object_set_new(o, "family", json_string(fam_short(mm->family)));
            json_object_set_new(o, "n", json_integer(mm->n));
            json_object_set_new(o, "measured_hz", jnum(mm->frequency_hz));
            json_object_set_new(o, "fitted", json_boolean(mm->n >= r->cfg.procedure_n_min &&
                                                          mm->n <= r->cfg.procedure_n_max));
            json_object_set_new(o, "baseline_hz", jnum(r->procedure[0].predicted_hz[i]));
            json_object_set_new(o, "baseline_error_pct", jnum(r->procedure[0].error_pct[i]));
            json_object_set_new(o, "extension_hz", jnum(r->procedure[1].predicted_hz[i]));
            json_object_set_new(o, "extension_error_pct", jnum(r->procedure[1].error_pct[i]));
            json_array_append_new(pm, o);
        }
        json_object_set_new(pr, "candidates", pc);
        json_object_set_new(pr, "modes", pm);
        json_object_set_new(root, "procedure", pr);
    }
    if (r->check.ran || r->check.note[0]) {
        const ema_diagnose_check *c = &r->check;
        json_t *o = json_object();
        json_object_set_new(o, "ran", json_boolean(c->ran));
        json_object_set_new(o, "adopted", json_boolean(c->adopted));
        json_object_set_new(o, "reason", json_string(c->reason == 1 ? "asymmetric-first"
                                                                    : "model-error"));
        json_object_set_new(o, "effect", json_string(ema_tire_effect_name(c->effect)));
        json_object_set_new(o, "per_wavenumber_n_modes", json_integer((json_int_t)c->first_n_modes));
        json_object_set_new(o, "per_wavenumber_delta_aicc", jnum(c->first_delta_aicc));
        if (c->ran) {
            json_object_set_new(o, "whole_set_n_modes",
                                json_integer((json_int_t)c->whole_set_n_modes));
            json_object_set_new(o, "whole_set_delta_aicc", jnum(c->whole_set_delta_aicc));
            json_object_set_new(o, "whole_set_best",
                                json_string(ema_tire_effect_name(c->whole_set_best)));
        } else {
            json_object_set_new(o, "note", json_string(c->note));
        }
        json_object_set_new(root, "whole_set_check", o);
    }
    json_t *jd = ema_tire_damping_json(r->damping, r->damping_note);
    if (!jd || json_object_set_new(root, "damping", jd)) {
        json_decref(root);
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    }
    ema_status st = ema_json_write(path, root, err);
    json_decref(root);
    return st;
}

ema_status ema_diagnose_write_md(const char *path, const ema_diagnose_result *r, ema_error *err)
{
    ema_outfile of;
    ema_status st = ema_outfile_open(&of, path, err);
    if (st)
        return st;
    FILE *f = of.fp;
    const ema_diagnose_candidate *b = &r->cand[0], *g = best_of(r);
    fprintf(f, "# Diagnosis of the tire model\n\n");
    fprintf(f, "Best: **%s**%s\n\n", ema_tire_effect_name(r->cand[r->best].effect),
            r->best ? "" : " (no extension beats the paper's model decisively)");
    fprintf(f, "%s\n\n", r->evidence);
    fprintf(f, "Decision rule: an extension is named when its AICc is at least %.0f below the "
            "baseline's, its leave-one-mode-out RMS error is at least %.2g times smaller, it "
            "moves some predicted frequency by more than %.2g times that mode's uncertainty, and "
            "its parameter is inside its box.\n\n", -r->cfg.aicc_margin, r->cfg.cv_ratio,
            r->cfg.matter_sigma);
    fprintf(f, "## Candidates\n\n| candidate | parameters | RMS %% | max %% | AICc | dAICc | BIC "
            "| CV RMS %% | model error %% | max shift / sigma | identified effect parameter |\n"
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for (size_t k = 0; k < r->n_candidates; k++) {
        const ema_diagnose_candidate *c = &r->cand[k];
        if (!c->ok) {
            fprintf(f, "| %s | - | fit failed | | | | | | | | |\n",
                    ema_tire_effect_name(c->effect));
            continue;
        }
        const ema_tire_effect_param_info *pi = ema_tire_effect_param(c->effect);
        char pv[128] = "-";
        if (pi)
            snprintf(pv, sizeof pv, "%s = %.4g (%s)%s", pi->symbol, c->effect_value,
                     c->effect_at_bound ? "at a bound of its box" : "", c->vetoed
                                                                        ? ", vetoed by FRF"
                                                                        : "");
        if (pi && !c->effect_at_bound)
            snprintf(pv, sizeof pv, "%s = %.4g +- %.1f %%%s", pi->symbol, c->effect_value,
                     100.0 * c->effect_rel_std, c->vetoed ? ", vetoed by FRF" : "");
        fprintf(f, "| %s | %d | %.3f | %.3f | %.1f | %+.1f | %.1f | %.3f | %.3f | %.1f | %s |\n",
                ema_tire_effect_name(c->effect), c->n_params, c->rms_error_pct, c->max_error_pct,
                c->aicc, c->aicc - b->aicc, c->bic, c->cv_rms_error_pct, c->noise_pct,
                c->max_shift_sigma, pv);
    }
    fprintf(f, "\n## Identified parameters\n\n| candidate | free parameters (value +- standard "
            "error) | fixed |\n| --- | --- | --- |\n");
    for (size_t k = 0; k < r->n_candidates; k++) {
        const ema_diagnose_candidate *c = &r->cand[k];
        if (!c->ok)
            continue;
        char pl[1024];
        par_list(pl, sizeof pl, c);
        int ms_free = 0;
        for (int j = 0; j < c->n_free; j++)
            ms_free |= c->free_id[j] == EMA_TIRE_FIT_MS;
        fprintf(f, "| %s | %s | m_t = %.4g kg/m", ema_tire_effect_name(c->effect), pl,
                c->params.tread_mass_kg_per_m);
        if (!ms_free)
            fprintf(f, ", m_s = %.4g kg/m", c->params.sidewall_mass_kg_per_m);
        fprintf(f, " |\n");
    }
    fprintf(f, "\n## Per mode\n\n| family | n | member | measured Hz | uncertainty %% | baseline "
            "Hz | baseline error %% | %s Hz | %s error %% |\n| --- | --- | --- | --- | --- | --- "
            "| --- | --- | --- |\n", ema_tire_effect_name(g->effect),
            ema_tire_effect_name(g->effect));
    for (size_t i = 0; i < r->n_modes; i++) {
        const ema_tire_measured_mode *mm = &r->modes[i];
        fprintf(f, "| %s | %d | %s | %.3f | %.3f%s | %.3f | %+.2f | %.3f | %+.2f |\n",
                fam_short(mm->family), mm->n,
                r->member[i] == 0 ? "" : r->member[i] == 1 ? "lower" : "upper", mm->frequency_hz,
                r->uncertainty_pct[i], r->uncertainty_source[i] == 2   ? " (aliased)"
                                       : r->uncertainty_source[i] == 3 ? " (band edge)"
                                                                       : "",
                b->predicted_hz[i], b->error_pct[i], g->predicted_hz[i], g->error_pct[i]);
    }
    if (r->has_procedure) {
        const ema_diagnose_candidate *p0 = &r->procedure[0], *p1 = &r->procedure[1];
        char pl0[1024], pl1[1024];
        par_list(pl0, sizeof pl0, p0);
        par_list(pl1, sizeof pl1, p1);
        fprintf(f, "\n## The paper's procedure, extended\n\nIdentified from the %zu modes of "
                "n = %d..%d only, every mode predicted. Baseline: %s (RMS %.2f %% on the fitted "
                "modes); %s: %s (RMS %.2f %%). Modes missed by more than 5 %%: baseline %zu "
                "(largest %.2f %%), %s %zu (largest %.2f %%).\n\n",
                r->procedure_n_fitted, r->cfg.procedure_n_min, r->cfg.procedure_n_max, pl0,
                p0->fitted_rms_error_pct, ema_tire_effect_name(p1->effect), pl1,
                p1->fitted_rms_error_pct, p0->n_outside_5pct, p0->max_error_pct,
                ema_tire_effect_name(p1->effect), p1->n_outside_5pct, p1->max_error_pct);
        fprintf(f, "| family | n | fitted | measured Hz | baseline Hz | baseline error %% | %s Hz "
                "| %s error %% |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n",
                ema_tire_effect_name(p1->effect), ema_tire_effect_name(p1->effect));
        for (size_t i = 0; i < r->n_modes; i++) {
            const ema_tire_measured_mode *mm = &r->modes[i];
            int fit = mm->n >= r->cfg.procedure_n_min && mm->n <= r->cfg.procedure_n_max;
            fprintf(f, "| %s | %d | %s | %.3f | %.3f | %+.2f | %.3f | %+.2f |\n",
                    fam_short(mm->family), mm->n, fit ? "yes" : "", mm->frequency_hz,
                    p0->predicted_hz[i], p0->error_pct[i], p1->predicted_hz[i], p1->error_pct[i]);
        }
    }
    if (r->has_frf) {
        fprintf(f, "\n## FRF evidence\n\n");
        if (r->frf.has_rim)
            fprintf(f, "- rim response / tread response: %.1f dB\n", r->frf.rim_to_tread_db);
        fprintf(f, "- tread FRF at the %zu resonances in band: %.1f .. %.1f dB\n",
                r->frf.n_resonances, r->frf.tread_peak_db[1], r->frf.tread_peak_db[0]);
        fprintf(f, "- anti-resonances between them: %zu\n", r->frf.n_antiresonances);
    }
    if (r->check.ran || r->check.note[0]) {
        const ema_diagnose_check *c = &r->check;
        fprintf(f, "\n## Whole-set check\n\nOn the %zu modes identified per wavenumber the "
                "baseline was kept; %s ranked first (dAICc %+.1f)%s. ", c->first_n_modes,
                ema_tire_effect_name(c->effect), c->first_delta_aicc,
                c->reason == 2 ? " and the baseline left a model error beyond the modes' "
                                 "uncertainties" : "");
        if (c->ran)
            fprintf(f, "On the %zu modes identified on the whole set the diagnosis names %s "
                    "(dAICc %+.1f). %s\n", c->whole_set_n_modes,
                    ema_tire_effect_name(c->whole_set_best), c->whole_set_delta_aicc,
                    c->adopted ? "The tables above are the whole set's."
                               : "The tables above are the per-wavenumber ones.");
        else
            fprintf(f, "The check did not run: %s.\n", c->note);
    }
    ema_tire_damping_md(f, r->damping, r->damping_note);
    if (ferror(f)) {
        ema_outfile_abort(&of);
        return ema_fail(err, EMA_EIO, "%s: write error", path);
    }
    return ema_outfile_commit(&of, err);
}
