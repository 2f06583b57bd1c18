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

#define NB 4 /* identified baseline stiffnesses */
static const int base_id[NB] = {EMA_TIRE_FIT_EI, EMA_TIRE_FIT_T, EMA_TIRE_FIT_K1,
                                EMA_TIRE_FIT_K2};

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
}

/* ---- the model of the measured table ---- */

typedef struct {
    ema_tire_params p;         /* working copy */
    int n_par;                 /* NB or NB + 1 */
    int n_segments;
    size_t m;                  /* modes */
    const ema_tire_measured_mode *modes;
    const int *member;
    long skip;                 /* mode left out (cross-validation), -1 none */
    double *pred;              /* m predicted frequencies */
} model_ctx;

static void set_x(model_ctx *c, const double *x)
{
    for (int j = 0; j < NB; j++)
        ema_tire_fit_param_set(&c->p, base_id[j], exp(x[j]));
    if (c->n_par > NB)
        ema_tire_effect_param_set(&c->p, exp(x[NB]));
}

/* predictions of every mode at x; 0 or -1 */
static int predict(model_ctx *c, const double *x)
{
    set_x(c, x);
    double fc[EMA_TIRE_MAX_N + 1][2], fs[EMA_TIRE_MAX_N + 1][2];
    char done[EMA_TIRE_MAX_N + 1] = {0};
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

static int residual(const double *x, double *r, void *vctx)
{
    model_ctx *c = vctx;
    if (predict(c, x))
        return -1;
    size_t k = 0;
    for (size_t i = 0; i < c->m; i++)
        if ((long)i != c->skip)
            r[k++] = c->pred[i] / c->modes[i].frequency_hz - 1.0;
    return 0;
}

static double cost(const double *x, void *vctx)
{
    model_ctx *c = vctx;
    double r[256];
    if (residual(x, r, c))
        return HUGE_VAL;
    double s = 0.0;
    for (size_t i = 0; i + (c->skip >= 0) < c->m; i++)
        s += r[i] * r[i];
    return s;
}

/* Fit: GA over the box, then LM from the GA's best and from each start in starts (n_starts x
 * n_par); x receives the best. Returns EMA_OK or the first error. */
static ema_status fit(model_ctx *c, const double *lo, const double *hi, const double *starts,
                      int n_starts, const ema_diagnose_config *cfg, double *x, double *rss,
                      double *rel_std_last, ema_error *err)
{
    ema_tire_fit_ga_config ga = ema_tire_fit_ga_config_default();
    ga.generations = cfg->generations;
    ga.seed = cfg->seed;
    ema_tire_fit_lm_config lm = ema_tire_fit_lm_config_default();
    lm.max_iterations = 100;
    size_t np = (size_t)c->n_par, m = c->m - (c->skip >= 0);
    double xg[EMA_TIRE_FIT_MAX_PAR], best[EMA_TIRE_FIT_MAX_PAR], fb = HUGE_VAL;
    ema_status st = ema_tire_fit_ga(cost, c, np, lo, hi, &ga, xg, NULL, NULL, NULL, err);
    if (st)
        return st;
    *rel_std_last = NAN;
    for (int s = -1; s < n_starts; s++) {
        double xs[EMA_TIRE_FIT_MAX_PAR];
        memcpy(xs, s < 0 ? xg : starts + (size_t)s * np, np * sizeof *xs);
        ema_tire_fit_lm_result res;
        ema_status ls = ema_tire_fit_lm(residual, c, np, m, xs, &lm, &res, NULL);
        if (ls != EMA_OK && ls != EMA_ESINGULAR)
            continue;
        if (res.rss < fb) {
            fb = res.rss;
            memcpy(best, xs, np * sizeof *xs);
            *rel_std_last = res.std_error[np - 1];
        }
    }
    if (!(fb < HUGE_VAL))
        return ema_fail(err, EMA_ENOCONV, "no start of the refinement converged");
    memcpy(x, best, np * sizeof *x);
    *rss = fb;
    return EMA_OK;
}

static ema_status score(model_ctx *c, const double *x, ema_diagnose_candidate *cd,
                        const ema_diagnose_config *cfg, ema_error *err)
{
    size_t m = c->m;
    int k = c->n_par;
    c->skip = -1;
    if (predict(c, x))
        return ema_fail(err, EMA_EINTERNAL, "model not evaluable at its own fit");
    double rss = 0.0, mx = 0.0;
    for (size_t i = 0; i < m; i++) {
        cd->predicted_hz[i] = c->pred[i];
        cd->error_pct[i] = 100.0 * (c->pred[i] / c->modes[i].frequency_hz - 1.0);
        rss += 1e-4 * cd->error_pct[i] * cd->error_pct[i];
        mx = fmax(mx, fabs(cd->error_pct[i]));
    }
    set_x(c, x);
    cd->params = c->p;
    cd->rss = rss;
    cd->rms_error_pct = 100.0 * sqrt(rss / (double)m);
    cd->max_error_pct = mx;
    cd->n_params = k;
    double ll = (double)m * log(fmax(rss, 1e-300) / (double)m);
    cd->aicc = (double)m > k + 1 ? ll + 2.0 * k + 2.0 * k * (k + 1.0) / ((double)m - k - 1.0)
                                 : INFINITY;
    cd->bic = ll + k * log((double)m);
    /* leave one mode out: refit the others by LM from x, predict the one left out */
    ema_tire_fit_lm_config lm = ema_tire_fit_lm_config_default();
    lm.max_iterations = 60;
    double cv = 0.0;
    for (size_t i = 0; i < m; i++) {
        double xs[EMA_TIRE_FIT_MAX_PAR];
        memcpy(xs, x, (size_t)k * sizeof *xs);
        c->skip = (long)i;
        ema_tire_fit_lm_result r;
        if (m - 1 >= (size_t)k)
            (void)ema_tire_fit_lm(residual, c, (size_t)k, m - 1, xs, &lm, &r, NULL);
        c->skip = -1;
        if (predict(c, xs))
            memcpy(xs, x, (size_t)k * sizeof *xs), predict(c, xs);
        double e = c->pred[i] / c->modes[i].frequency_hz - 1.0;
        cv += e * e;
    }
    cd->cv_rms_error_pct = 100.0 * sqrt(cv / (double)m);
    (void)cfg;
    return EMA_OK;
}

void ema_diagnose_result_free(ema_diagnose_result *res)
{
    if (!res)
        return;
    for (size_t j = 0; j < res->n_candidates && res->cand; j++) {
        free(res->cand[j].predicted_hz);
        free(res->cand[j].error_pct);
    }
    free(res->cand);
    ema_tire_damping_result_free(res->damping);
    free(res->modes);
    free(res->member);
    free(res);
}

static const char *fam_short(int f)
{
    return f == EMA_TIRE_FAMILY_SAME ? "same-direction" : "opposite-direction";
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
    ADD("The paper's model (4 identified stiffnesses, masses fixed) reproduces the %zu measured "
        "modes with an RMS error of %.2f %% and a largest error of %.2f %%; its largest misses "
        "are", r->n_modes, base->rms_error_pct, base->max_error_pct);
    for (int k = 0; k < 3 && worst[k] >= 0; k++) {
        const ema_tire_measured_mode *mm = &r->modes[worst[k]];
        ADD("%s the %s n = %d mode (%.2f Hz, %+.2f %%)", k ? (k == 2 ? " and" : ",") : "",
            fam_short(mm->family), mm->n, mm->frequency_hz, base->error_pct[worst[k]]);
    }
    ADD(". ");
    if (r->n_split)
        ADD("%zu doublet(s) are measured split. ", r->n_split);
    if (r->has_frf && r->frf.has_rim)
        ADD("The rim responds at %.1f dB relative to the tread%s. ", r->frf.rim_to_tread_db,
            r->frf.rim_to_tread_db < -40.0 ? " (noise level: the rim does not move)" : "");
    if (r->best > 0) {
        const ema_diagnose_candidate *c = &r->cand[r->best];
        const ema_tire_effect_param_info *pi = ema_tire_effect_param(c->effect);
        char se[64] = "standard error not available: the Jacobian is ill-conditioned";
        if (isfinite(c->effect_rel_std))
            snprintf(se, sizeof se, "relative standard error %.1f %%", 100.0 * c->effect_rel_std);
        ADD("The cause named is %s: with %s = %.4g (%s) the RMS "
            "error falls to %.2f %% (x%.1f better), the largest to %.2f %%, AICc by %.1f and the "
            "leave-one-mode-out error from %.2f %% to %.2f %%; ",
            ema_tire_effect_name(c->effect), pi->symbol, c->effect_value, se, c->rms_error_pct,
            base->rms_error_pct / fmax(c->rms_error_pct, 1e-12), c->max_error_pct,
            c->aicc - base->aicc, base->cv_rms_error_pct, c->cv_rms_error_pct);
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
        if (r->runner_up > 0 && r->runner_up != r->best)
            ADD("Next best: %s (AICc %+.1f relative to the baseline).",
                ema_tire_effect_name(r->cand[r->runner_up].effect),
                r->cand[r->runner_up].aicc - base->aicc);
    } else {
        ADD("No candidate beats the baseline decisively (AICc lower by at least %.0f and a "
            "cross-validated error %.2g times lower): the baseline explains the data",
            -r->cfg.aicc_margin, r->cfg.cv_ratio);
        if (r->runner_up > 0) {
            const ema_diagnose_candidate *c = &r->cand[r->runner_up];
            ADD("; the best extension, %s, changes AICc by %+.1f and the cross-validated error "
                "from %.2f %% to %.2f %%%s.", ema_tire_effect_name(c->effect),
                c->aicc - base->aicc, base->cv_rms_error_pct, c->cv_rms_error_pct,
                c->vetoed ? " and is contradicted by the FRF evidence" : "");
        } else {
            ADD(".");
        }
    }
#undef ADD
}

ema_status ema_diagnose_run(const ema_tire_measured *meas, const ema_diagnose_frf_evidence *frf,
                            const ema_diagnose_config *cfg, ema_diagnose_result **out,
                            ema_error *err)
{
    *out = NULL;
    if (!meas || !cfg)
        return ema_fail(err, EMA_EINVAL, "diagnosis: NULL argument");
    if (cfg->generations < 1 || !(cfg->aicc_margin < 0) || !(cfg->cv_ratio >= 1) ||
        (cfg->n_segments != 0 && (cfg->n_segments < 3 ||
                                  cfg->n_segments > EMA_TIRE_MAX_SEGMENTS)))
        return ema_fail(err, EMA_EINVAL, "diagnosis settings: expected generations >= 1, "
                        "aicc_margin < 0, cv_ratio >= 1, n_segments 0 or 3..%d",
                        EMA_TIRE_MAX_SEGMENTS);
    ema_status st = ema_tire_params_check(&cfg->start, err);
    if (st) {
        ema_error_prefix(err, "start parameters");
        return st;
    }
    size_t m = 0;
    for (size_t i = 0; i < meas->n_modes; i++) {
        const ema_tire_measured_mode *mm = &meas->modes[i];
        if ((mm->family == EMA_TIRE_FAMILY_SAME || mm->family == EMA_TIRE_FAMILY_OPPOSITE) &&
            mm->n >= 0 && mm->n <= EMA_TIRE_MAX_N && mm->frequency_hz > 0 &&
            (cfg->n_segments == 0 || mm->n <= cfg->n_segments / 2))
            m++;
    }
    if (m < NB + 3 || m > 256)
        return ema_fail(err, EMA_ENODATA, "%zu usable measured modes: expected 7..256 (family, n "
                        "and frequency known)", m);
    ema_diagnose_result *r = ema_calloc(1, sizeof *r);
    if (!r)
        return ema_fail(err, EMA_ENOMEM, "diagnosis: out of memory");
    r->cfg = *cfg;
    r->n_modes = m;
    r->modes = ema_calloc(m, sizeof *r->modes);
    r->member = ema_calloc(m, sizeof *r->member);
    int n_cand = 1;
    for (int e = 1; e < EMA_TIRE_EFFECT_COUNT; e++)
        n_cand += (cfg->effects >> e) & 1u;
    r->cand = ema_calloc((size_t)n_cand, sizeof *r->cand);
    double *pred = ema_calloc(m, sizeof *pred);
    if (!r->modes || !r->member || !r->cand || !pred) {
        st = ema_fail(err, EMA_ENOMEM, "diagnosis: out of memory");
        goto done;
    }
    r->n_candidates = (size_t)n_cand;
    for (int j = 0; j < n_cand; j++) {
        r->cand[j].predicted_hz = ema_calloc(m, sizeof(double));
        r->cand[j].error_pct = ema_calloc(m, sizeof(double));
        if (!r->cand[j].predicted_hz || !r->cand[j].error_pct) {
            st = ema_fail(err, EMA_ENOMEM, "diagnosis: out of memory");
            goto done;
        }
    }
    m = 0;
    for (size_t i = 0; i < meas->n_modes; i++) {
        const ema_tire_measured_mode *mm = &meas->modes[i];
        if ((mm->family == EMA_TIRE_FAMILY_SAME || mm->family == EMA_TIRE_FAMILY_OPPOSITE) &&
            mm->n >= 0 && mm->n <= EMA_TIRE_MAX_N && mm->frequency_hz > 0 &&
            (cfg->n_segments == 0 || mm->n <= cfg->n_segments / 2))
            r->modes[m++] = *mm;
    }
    /* split doublets: a (family, n) listed twice */
    for (size_t i = 0; i < m; i++)
        for (size_t j = i + 1; j < m; j++)
            if (r->modes[i].family == r->modes[j].family && r->modes[i].n == r->modes[j].n &&
                r->member[i] == 0 && r->member[j] == 0 && r->modes[i].n > 0) {
                int lo = r->modes[i].frequency_hz <= r->modes[j].frequency_hz;
                r->member[i] = lo ? 1 : 2;
                r->member[j] = lo ? 2 : 1;
                r->n_split++;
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
    c.skip = -1;
    c.pred = pred;

    /* baseline */
    double xb[EMA_TIRE_FIT_MAX_PAR], lo[EMA_TIRE_FIT_MAX_PAR], hi[EMA_TIRE_FIT_MAX_PAR];
    c.p = cfg->start;
    c.p.effect = EMA_TIRE_EFFECT_NONE;
    c.n_par = NB;
    for (int j = 0; j < NB; j++) {
        double v = ema_tire_fit_param_get(&cfg->start, base_id[j]);
        lo[j] = log(v / 30.0);
        hi[j] = log(v * 30.0);
        xb[j] = log(v);
    }
    double rss, rs;
    ema_diagnose_candidate *cb = &r->cand[0];
    cb->effect = EMA_TIRE_EFFECT_NONE;
    cb->effect_value = cb->effect_rel_std = NAN;
    double start0[EMA_TIRE_FIT_MAX_PAR];
    memcpy(start0, xb, sizeof start0);
    if ((st = fit(&c, lo, hi, start0, 1, cfg, xb, &rss, &rs, err)) ||
        (st = score(&c, xb, cb, cfg, err))) {
        ema_error_prefix(err, "baseline");
        goto done;
    }
    cb->ok = 1;

    /* extensions: the baseline's stiffnesses +- a factor 3, the effect parameter over its box */
    int j = 1;
    for (int e = 1; e < EMA_TIRE_EFFECT_COUNT; e++) {
        if (!((cfg->effects >> e) & 1u))
            continue;
        ema_diagnose_candidate *cd = &r->cand[j++];
        cd->effect = (ema_tire_effect)e;
        cd->effect_value = cd->effect_rel_std = NAN;
        const ema_tire_effect_param_info *pi = ema_tire_effect_param(cd->effect);
        c.p = cfg->start;
        c.p.effect = cd->effect;
        c.n_par = NB + 1;
        for (int k = 0; k < NB; k++) {
            lo[k] = xb[k] - log(3.0);
            hi[k] = xb[k] + log(3.0);
        }
        lo[NB] = log(pi->lower);
        hi[NB] = log(pi->upper);
        enum { NS = 5 };
        double starts[NS * (NB + 1)];
        for (int s = 0; s < NS; s++) {
            memcpy(starts + s * (NB + 1), xb, NB * sizeof(double));
            starts[s * (NB + 1) + NB] = lo[NB] + (hi[NB] - lo[NB]) * (s + 0.5) / NS;
        }
        double x[EMA_TIRE_FIT_MAX_PAR];
        ema_error e2;
        if (fit(&c, lo, hi, starts, NS, cfg, x, &rss, &rs, &e2) != EMA_OK ||
            score(&c, x, cd, cfg, &e2) != EMA_OK)
            continue; /* not ok: left out of the ranking */
        cd->ok = 1;
        cd->effect_value = exp(x[NB]);
        cd->effect_rel_std = rs;
        if (frf && frf->has_rim && cd->effect == EMA_TIRE_EFFECT_RIM_FLEXIBILITY &&
            frf->rim_to_tread_db < -40.0)
            cd->vetoed = 1;
    }
    /* a rim that responds above the noise (FRF evidence) contradicts every extension with a
     * fixed rim, provided the flexible rim itself beats the baseline decisively */
    if (frf && frf->has_rim && frf->rim_to_tread_db >= -40.0) {
        const ema_diagnose_candidate *rc = NULL;
        for (int k = 1; k < n_cand; k++)
            if (r->cand[k].effect == EMA_TIRE_EFFECT_RIM_FLEXIBILITY && r->cand[k].ok)
                rc = &r->cand[k];
        if (rc && rc->aicc - cb->aicc <= cfg->aicc_margin &&
            rc->cv_rms_error_pct * cfg->cv_ratio <= cb->cv_rms_error_pct)
            for (int k = 1; k < n_cand; k++)
                if (r->cand[k].effect != EMA_TIRE_EFFECT_RIM_FLEXIBILITY)
                    r->cand[k].vetoed = 1;
    }
    /* ranking and decision */
    r->best = 0;
    r->runner_up = 0;
    for (int k = 1; k < n_cand; k++) {
        const ema_diagnose_candidate *cd = &r->cand[k];
        if (!cd->ok)
            continue;
        if (r->runner_up == 0 || cd->aicc < r->cand[r->runner_up].aicc)
            r->runner_up = k;
    }
    int bestk = 0;
    for (int k = 1; k < n_cand; k++) {
        const ema_diagnose_candidate *cd = &r->cand[k];
        if (!cd->ok || cd->vetoed)
            continue;
        if (cd->aicc - cb->aicc <= cfg->aicc_margin &&
            cd->cv_rms_error_pct * cfg->cv_ratio <= cb->cv_rms_error_pct &&
            (bestk == 0 || cd->aicc < r->cand[bestk].aicc))
            bestk = k;
    }
    r->best = bestk;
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

/* 1 if mode k of set is a rim mode or, with p, has a modal mass far from 1 (diagnose.h) */
static int left_out(const ema_mode_set *set, size_t k, const ema_tire_params *p)
{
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
        double mm = (c.n == 0 ? 2.0 : 1.0) * M_PI * p->belt_radius_m *
                    (p->tread_mass_kg_per_m * amp * amp + p->sidewall_mass_kg_per_m * v * v);
        if (!(mm >= 0.5 && mm <= 2.0))
            return 1;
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
    size_t keep = 0, left = 0;
    for (size_t i = 0; i < m->n_modes; i++) {
        int rim = 0;
        for (size_t k = 0; k < set->n_modes; k++)
            if (set->modes[k].index == m->modes[i].order) {
                rim = left_out(set, k, p);
                break;
            }
        if (rim)
            left++;
        else
            m->modes[keep++] = m->modes[i];
    }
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
    json_object_set_new(root, "baseline", jb);
    for (size_t k = 0; k < r->n_candidates; k++) {
        const ema_diagnose_candidate *c = &r->cand[k];
        json_t *o = json_object(), *pp = json_object();
        json_object_set_new(o, "name", json_string(ema_tire_effect_name(c->effect)));
        json_object_set_new(o, "fitted", json_boolean(c->ok));
        json_object_set_new(o, "n_params", json_integer(c->n_params));
        json_object_set_new(o, "rms_error_pct", jnum(c->ok ? c->rms_error_pct : NAN));
        json_object_set_new(o, "max_error_pct", jnum(c->ok ? c->max_error_pct : NAN));
        json_object_set_new(o, "aicc", jnum(c->ok ? c->aicc : NAN));
        json_object_set_new(o, "bic", jnum(c->ok ? c->bic : NAN));
        json_object_set_new(o, "cv_rms_error_pct", jnum(c->ok ? c->cv_rms_error_pct : NAN));
        json_object_set_new(o, "delta_aicc", jnum(c->ok ? c->aicc - b->aicc : NAN));
        json_object_set_new(o, "vetoed_by_frf", json_boolean(c->vetoed));
        if (c->ok) {
            for (int j = 0; j < NB; j++) {
                char key[64];
                snprintf(key, sizeof key, "%s", ema_tire_fit_param_name(base_id[j]));
                json_object_set_new(pp, key, jnum(ema_tire_fit_param_get(&c->params,
                                                                         base_id[j])));
            }
            const ema_tire_effect_param_info *pi = ema_tire_effect_param(c->effect);
            if (pi) {
                json_object_set_new(pp, pi->symbol, jnum(c->effect_value));
                json_object_set_new(o, "effect_param_key", json_string(pi->key));
                json_object_set_new(o, "effect_param_rel_std", jnum(c->effect_rel_std));
            }
        }
        json_object_set_new(o, "params", pp);
        json_array_append_new(cands, o);
    }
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
        json_object_set_new(root, "best_extension_not_named", jr);
    }
    json_object_set_new(root, "evidence", json_string(r->evidence));
    json_t *th = json_object();
    json_object_set_new(th, "delta_aicc_max", json_real(r->cfg.aicc_margin));
    json_object_set_new(th, "cv_ratio_min", json_real(r->cfg.cv_ratio));
    json_object_set_new(root, "decision_threshold", th);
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
            "baseline's and its leave-one-mode-out RMS error is at least %.2g times smaller.\n\n",
            -r->cfg.aicc_margin, r->cfg.cv_ratio);
    fprintf(f, "## Candidates\n\n| candidate | parameters | RMS %% | max %% | AICc | dAICc | BIC "
            "| CV RMS %% | identified effect parameter |\n| --- | --- | --- | --- | --- | --- | "
            "--- | --- | --- |\n");
    for (size_t k = 0; k < r->n_candidates; k++) {
        const ema_diagnose_candidate *c = &r->cand[k];
        if (!c->ok) {
            fprintf(f, "| %s | - | fit failed | | | | | | |\n", ema_tire_effect_name(c->effect));
            continue;
        }
        const ema_tire_effect_param_info *pi = ema_tire_effect_param(c->effect);
        char pv[96] = "-";
        if (pi)
            snprintf(pv, sizeof pv, "%s = %.4g (+- %.1f %%)%s", pi->symbol, c->effect_value,
                     100.0 * c->effect_rel_std, c->vetoed ? ", vetoed by FRF" : "");
        fprintf(f, "| %s | %d | %.3f | %.3f | %.1f | %+.1f | %.1f | %.3f | %s |\n",
                ema_tire_effect_name(c->effect), c->n_params, c->rms_error_pct, c->max_error_pct,
                c->aicc, c->aicc - b->aicc, c->bic, c->cv_rms_error_pct, pv);
    }
    fprintf(f, "\n## Per mode\n\n| family | n | member | measured Hz | baseline Hz | baseline "
            "error %% | %s Hz | %s error %% |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n",
            ema_tire_effect_name(g->effect), ema_tire_effect_name(g->effect));
    for (size_t i = 0; i < r->n_modes; i++) {
        const ema_tire_measured_mode *mm = &r->modes[i];
        fprintf(f, "| %s | %d | %s | %.3f | %.3f | %+.2f | %.3f | %+.2f |\n",
                fam_short(mm->family), mm->n,
                r->member[i] == 0 ? "" : r->member[i] == 1 ? "lower" : "upper", mm->frequency_hz,
                b->predicted_hz[i], b->error_pct[i], g->predicted_hz[i], g->error_pct[i]);
    }
    if (r->has_frf) {
        fprintf(f, "\n## FRF evidence\n\n");
        if (r->frf.has_rim)
            fprintf(f, "- rim response / tread response: %.1f dB\n", r->frf.rim_to_tread_db);
        fprintf(f, "- tread FRF at the %zu resonances in band: %.1f .. %.1f dB\n",
                r->frf.n_resonances, r->frf.tread_peak_db[1], r->frf.tread_peak_db[0]);
        fprintf(f, "- anti-resonances between them: %zu\n", r->frf.n_antiresonances);
    }
    ema_tire_damping_md(f, r->damping, r->damping_note);
    if (ferror(f)) {
        ema_outfile_abort(&of);
        return ema_fail(err, EMA_EIO, "%s: write error", path);
    }
    return ema_outfile_commit(&of, err);
}
