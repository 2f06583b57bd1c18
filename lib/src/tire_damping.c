/* Damping of the tire model from measured modal damping ratios: strain-energy fractions per
 * wavenumber, proportional and modal strain-energy laws fitted by non-negative least squares,
 * ranked by AICc (docs/diagnosis.md, "Damping"). */
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ema/tire_damping.h"
#include "ema/tire_effects.h"
#include "internal.h"

static const char *const term_names[EMA_TIRE_TERM_COUNT] = {
    "EI", "T", "k1", "k2", "G_s", "k_hub", "kappa_GA", "k_t", "EA"};

static const char *const term_units[EMA_TIRE_TERM_COUNT] = {
    "N m^2", "N", "N/m^2", "N/m^2", "N", "N/m", "N", "N/m^2", "N"};

const char *ema_tire_energy_term_name(int term)
{
    return term >= 0 && term < EMA_TIRE_TERM_COUNT ? term_names[term] : "?";
}

static const char *const law_names[EMA_TIRE_LAW_COUNT] = {"uniform-loss-factor", "rayleigh",
                                                          "caughey", "modal-strain-energy"};

const char *ema_tire_damping_law_name(int law)
{
    return law >= 0 && law < EMA_TIRE_LAW_COUNT ? law_names[law] : "?";
}

unsigned ema_tire_energy_terms(const ema_tire_params *p)
{
    unsigned t = (1u << EMA_TIRE_TERM_EI) | (1u << EMA_TIRE_TERM_T) | (1u << EMA_TIRE_TERM_K1) |
                 (1u << EMA_TIRE_TERM_K2);
    switch (p->effect) {
    case EMA_TIRE_EFFECT_SIDEWALL_SHEAR: t |= 1u << EMA_TIRE_TERM_GS; break;
    case EMA_TIRE_EFFECT_RIM_FLEXIBILITY: t |= 1u << EMA_TIRE_TERM_KHUB; break;
    case EMA_TIRE_EFFECT_TREAD_ROTARY_INERTIA: t |= 1u << EMA_TIRE_TERM_KGA; break;
    case EMA_TIRE_EFFECT_TANGENTIAL:
        t |= (1u << EMA_TIRE_TERM_KT) | (1u << EMA_TIRE_TERM_EA);
        break;
    default: break;
    }
    return t;
}

/* the parameter of p that scales term j */
static double *term_field(ema_tire_params *p, int j)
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
    default: return &p->membrane_stiffness_n;
    }
}

/* ---- strain energy of one mode ---- */

/* symbol of d/ds: n / R, or 2 sin(pi n / N) / ds for N segments */
static double symbol_q(const ema_tire_params *p, int N, int n)
{
    if (N <= 0)
        return (double)n / p->belt_radius_m;
    double ds = 2.0 * M_PI * p->belt_radius_m / N;
    return 2.0 * sin(M_PI * (double)n / N) / ds;
}

/* 1 if the added-mass effects, whose energies are those of their symmetric model */
static int added_mass(ema_tire_effect e)
{
    return e == EMA_TIRE_EFFECT_NONUNIFORMITY || e == EMA_TIRE_EFFECT_SENSOR_MASS;
}

/* The 2x2 problem of the paper's model (with G_s q^2 on the sidewall for the shear coupling):
 * eigenvalue, shape V/W from the better-conditioned row, energies of the shape W = 1. */
static ema_status closed_form(const ema_tire_params *p, int N, int family, int n,
                              ema_tire_mode_energy *e, ema_error *err)
{
    double q = symbol_q(p, N, n), q2 = q * q;
    double EI = p->bending_stiffness_n_m2, T = p->tension_n, k1 = p->k1_n_per_m2,
           k2 = p->k2_n_per_m2, mt = p->tread_mass_kg_per_m, ms = p->sidewall_mass_kg_per_m;
    double Gs = p->effect == EMA_TIRE_EFFECT_SIDEWALL_SHEAR ? p->sidewall_shear_n : 0.0;
    double k11 = EI * q2 * q2 + T * q2 + k1, k22 = k1 + k2 + Gs * q2;
    double a = k11 / mt, d = k22 / ms, c2 = k1 * k1 / (mt * ms);
    double hi = 0.5 * (a + d) + sqrt(0.25 * (a - d) * (a - d) + c2);
    double l = family == EMA_TIRE_FAMILY_OPPOSITE ? hi : (a * d - c2) / hi;
    /* V/W from the row whose diagonal suffers the least cancellation */
    double d1 = k11 - l * mt, d2 = k22 - l * ms;
    double c_1 = l * mt / fmax(fabs(d1), 1e-300), c_2 = l * ms / fmax(fabs(d2), 1e-300);
    double r = c_1 < c_2 ? d1 / k1 : k1 / d2;
    double kin = mt + ms * r * r;
    memset(e, 0, sizeof *e);
    e->omega2 = l;
    e->ratio = r;
    e->term[EMA_TIRE_TERM_EI] = EI * q2 * q2 / kin;
    e->term[EMA_TIRE_TERM_T] = T * q2 / kin;
    e->term[EMA_TIRE_TERM_K1] = k1 * (1.0 - r) * (1.0 - r) / kin;
    e->term[EMA_TIRE_TERM_K2] = k2 * r * r / kin;
    e->term[EMA_TIRE_TERM_GS] = Gs * q2 * r * r / kin;
    double s = 0.0;
    for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++)
        s += e->term[j];
    if (!(fabs(s - l) <= 1e-6 * l))
        return ema_fail(err, EMA_EINTERNAL, "%s n = %d: strain energy %.9g != omega^2 %.9g",
                        ema_tire_family_name((ema_tire_family)family), n, s, l);
    return EMA_OK;
}

/* omega^2 of the cos member of the family's mode of p */
static ema_status harmonic_l(const ema_tire_params *p, int N, int family, int n, double *l,
                             ema_error *err)
{
    double fc[2], fs[2];
    ema_status st = ema_tire_effect_harmonic(p, N, n, fc, fs, err);
    if (st)
        return st;
    double w = 2.0 * M_PI * fc[family];
    *l = w * w;
    return EMA_OK;
}

/* U_j = k_j d(omega^2)/d(k_j) by central differences (omega^2 is linear in each stiffness's
 * energy; mass-normalised shapes, so the kinetic term is 1) */
static ema_status sensitivity(const ema_tire_params *p, int N, int family, int n,
                              ema_tire_mode_energy *e, ema_error *err)
{
    const double h = 1e-4;
    ema_tire_params b = *p;
    memset(e, 0, sizeof *e);
    e->ratio = NAN;
    ema_status st = harmonic_l(&b, N, family, n, &e->omega2, err);
    if (st)
        return st;
    unsigned terms = ema_tire_energy_terms(&b);
    double s = 0.0;
    for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++) {
        if (!((terms >> j) & 1u))
            continue;
        double *f = term_field(&b, j), v = *f, lp, lm;
        if (v == 0.0)
            continue;
        *f = v * (1.0 + h);
        st = harmonic_l(&b, N, family, n, &lp, err);
        *f = v * (1.0 - h);
        if (!st)
            st = harmonic_l(&b, N, family, n, &lm, err);
        *f = v;
        if (st)
            return st;
        e->term[j] = (lp - lm) / (2.0 * h);
        s += e->term[j];
    }
    if (!(fabs(s - e->omega2) <= 1e-6 * e->omega2))
        return ema_fail(err, EMA_EINTERNAL, "%s n = %d: the stiffness sensitivities add up to "
                        "%.9g, not omega^2 = %.9g (a stiffness of the model is not a term)",
                        ema_tire_family_name((ema_tire_family)family), n, s, e->omega2);
    return EMA_OK;
}

ema_status ema_tire_mode_energy_compute(const ema_tire_params *p, int n_segments, int family,
                                        int n, ema_tire_energy_method method,
                                        ema_tire_mode_energy *out, ema_error *err)
{
    ema_status st = ema_tire_params_check(p, err);
    if (st)
        return st;
    if (family != EMA_TIRE_FAMILY_SAME && family != EMA_TIRE_FAMILY_OPPOSITE)
        return ema_fail(err, EMA_EINVAL, "family %d: expected same- or opposite-direction",
                        family);
    if (n_segments != 0 && (n_segments < 3 || n_segments > EMA_TIRE_MAX_SEGMENTS))
        return ema_fail(err, EMA_EINVAL, "n_segments = %d: expected 0 or 3..%d", n_segments,
                        EMA_TIRE_MAX_SEGMENTS);
    if (n < 0 || n > EMA_TIRE_MAX_N || (n_segments > 0 && n > n_segments / 2))
        return ema_fail(err, EMA_EINVAL, "wavenumber n = %d: expected 0..%d", n,
                        n_segments > 0 ? n_segments / 2 : EMA_TIRE_MAX_N);
    if ((int)method < EMA_TIRE_ENERGY_AUTO || (int)method > EMA_TIRE_ENERGY_SENSITIVITY)
        return ema_fail(err, EMA_EINVAL, "energy method %d: expected auto, closed form or "
                        "sensitivity", (int)method);
    ema_tire_params b = *p;
    if (added_mass(b.effect))
        b.effect = EMA_TIRE_EFFECT_NONE;
    if (!ema_tire_effect_symmetric(b.effect))
        return ema_fail(err, EMA_EINVAL, "effect %s: no per-harmonic model",
                        ema_tire_effect_name(b.effect));
    int has_cf = b.effect == EMA_TIRE_EFFECT_NONE || b.effect == EMA_TIRE_EFFECT_SIDEWALL_SHEAR;
    if (method == EMA_TIRE_ENERGY_CLOSED_FORM && !has_cf)
        return ema_fail(err, EMA_EINVAL, "effect %s: no closed form of the strain energy (use "
                        "the sensitivity method)", ema_tire_effect_name(p->effect));
    if (method == EMA_TIRE_ENERGY_SENSITIVITY || !has_cf) {
        st = sensitivity(&b, n_segments, family, n, out, err);
    } else {
        st = closed_form(&b, n_segments, family, n, out, err);
        if (!st && method == EMA_TIRE_ENERGY_AUTO) {
            /* the closed form must be the model the frequencies come from */
            double l;
            if ((st = harmonic_l(&b, n_segments, family, n, &l, err)))
                return st;
            if (!(fabs(l - out->omega2) <= 1e-8 * l))
                st = sensitivity(&b, n_segments, family, n, out, err);
        }
    }
    if (st)
        return st;
    double s = 0.0;
    for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++)
        s += out->term[j];
    for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++)
        out->fraction[j] = s > 0 ? fmax(out->term[j], 0.0) / s : 0.0;
    return EMA_OK;
}

/* ---- non-negative linear least squares ----
 * y ~ A x, x >= 0 (A m x k column-major, k <= EMA_TIRE_DAMPING_MAX_PAR, row skip left out,
 * none if skip < 0). The optimum is the unconstrained least-squares solution on its set of positive
 * parameters, so the least residual over every subset whose solution is positive is it. */

typedef struct {
    double x[EMA_TIRE_DAMPING_MAX_PAR];
    double var[EMA_TIRE_DAMPING_MAX_PAR]; /* diag((A_S^T A_S)^-1), NaN outside S */
    unsigned set;                          /* positive parameters */
    double rss;
} ls_fit;

static int n_bits(unsigned v)
{
    int c = 0;
    for (; v; v &= v - 1)
        c++;
    return c;
}

/* least squares on the columns of mask; 0, 1 if ill-conditioned or a value <= 0, -1 no memory */
static int ls_subset(const double *A, size_t m, int k, const double *y, long skip, unsigned mask,
                     ls_fit *f)
{
    int col[EMA_TIRE_DAMPING_MAX_PAR], s = 0;
    for (int j = 0; j < k; j++)
        if ((mask >> j) & 1u)
            col[s++] = j;
    size_t mr = m - (skip >= 0);
    if (mr < (size_t)s)
        return 1;
    double *B = malloc(mr * (size_t)s * sizeof *B), *U = malloc(mr * (size_t)s * sizeof *U);
    double sv[EMA_TIRE_DAMPING_MAX_PAR], Vt[EMA_TIRE_DAMPING_MAX_PAR * EMA_TIRE_DAMPING_MAX_PAR],
        sup[EMA_TIRE_DAMPING_MAX_PAR], scale[EMA_TIRE_DAMPING_MAX_PAR];
    if (!B || !U) {
        free(B), free(U);
        return -1;
    }
    for (int c = 0; c < s; c++) {
        double nn = 0.0;
        size_t r = 0;
        for (size_t i = 0; i < m; i++)
            if ((long)i != skip) {
                double v = A[i + (size_t)col[c] * m];
                B[r++ + (size_t)c * mr] = v;
                nn += v * v;
            }
        scale[c] = nn > 0 ? sqrt(nn) : 1.0;
        for (size_t i = 0; i < mr; i++)
            B[i + (size_t)c * mr] /= scale[c];
    }
    lapack_int info = LAPACKE_dgesvd(LAPACK_COL_MAJOR, 'S', 'S', (lapack_int)mr, (lapack_int)s, B,
                                     (lapack_int)mr, sv, U, (lapack_int)mr, Vt, (lapack_int)s,
                                     sup);
    int rc = 0;
    if (info != 0 || !(sv[s - 1] > 1e-10 * sv[0])) {
        rc = 1;
        goto out;
    }
    double uty[EMA_TIRE_DAMPING_MAX_PAR];
    for (int l = 0; l < s; l++) {
        double t = 0.0;
        size_t r = 0;
        for (size_t i = 0; i < m; i++)
            if ((long)i != skip)
                t += U[r++ + (size_t)l * mr] * y[i];
        uty[l] = t / sv[l];
    }
    for (int j = 0; j < k; j++)
        f->x[j] = 0.0, f->var[j] = NAN;
    for (int c = 0; c < s; c++) {
        double x = 0.0, v = 0.0;
        for (int l = 0; l < s; l++) {
            double vt = Vt[l + c * s];
            x += vt * uty[l];
            v += vt * vt / (sv[l] * sv[l]);
        }
        f->x[col[c]] = x / scale[c];
        f->var[col[c]] = v / (scale[c] * scale[c]);
        if (!(f->x[col[c]] > 0))
            rc = 1;
    }
    f->rss = 0.0;
    for (size_t i = 0; i < m; i++) {
        if ((long)i == skip)
            continue;
        double pr = 0.0;
        for (int j = 0; j < k; j++)
            pr += A[i + (size_t)j * m] * f->x[j];
        f->rss += (pr - y[i]) * (pr - y[i]);
    }
    f->set = mask;
out:
    free(B);
    free(U);
    return rc;
}

/* non-negative least squares by the subsets; 0, or -1 no memory */
static int nnls(const double *A, size_t m, int k, const double *y, long skip, ls_fit *best)
{
    memset(best, 0, sizeof *best);
    best->rss = 0.0;
    for (size_t i = 0; i < m; i++)
        if ((long)i != skip)
            best->rss += y[i] * y[i];
    for (int j = 0; j < k; j++)
        best->var[j] = NAN;
    int best_size = 0;
    for (unsigned mask = 1; mask < (1u << k); mask++) {
        ls_fit f;
        int rc = ls_subset(A, m, k, y, skip, mask, &f);
        if (rc < 0)
            return -1;
        if (rc)
            continue;
        int size = n_bits(mask);
        if (f.rss < best->rss * (1.0 - 1e-12) ||
            (f.rss <= best->rss * (1.0 + 1e-12) && size < best_size)) {
            *best = f;
            best_size = size;
        }
    }
    return 0;
}

/* ---- the fit ---- */

void ema_tire_damping_config_default(ema_tire_damping_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->laws = (1u << EMA_TIRE_LAW_COUNT) - 1u;
    cfg->n_segments = 0;
    cfg->aicc_margin = 2.0;
    cfg->min_energy_fraction = 1e-3;
}

void ema_tire_damping_result_free(ema_tire_damping_result *r)
{
    if (!r)
        return;
    for (size_t k = 0; k < EMA_TIRE_LAW_COUNT; k++) {
        free(r->cand[k].predicted);
        free(r->cand[k].error_pts);
    }
    free(r->modes);
    free(r->fraction);
    free(r);
}

/* basis of law for a mode: ratio = sum_j x_j basis[j] (fr: the mode's energy fractions over
 * the terms of terms_mse, in order); returns k */
static int law_basis(int law, double f_hz, const double *fr, unsigned terms_mse, double *basis)
{
    double w = 2.0 * M_PI * f_hz;
    switch (law) {
    case EMA_TIRE_LAW_UNIFORM: basis[0] = 0.5; return 1;
    case EMA_TIRE_LAW_RAYLEIGH:
        basis[0] = 0.5 / w;
        basis[1] = 0.5 * w;
        return 2;
    case EMA_TIRE_LAW_CAUGHEY:
        basis[0] = 0.5 / w;
        basis[1] = 0.5 * w;
        basis[2] = 0.5 * w * w * w;
        return 3;
    default: {
        int k = 0;
        for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++)
            if ((terms_mse >> j) & 1u)
                basis[k++] = 0.5 * fr[j];
        return k;
    }
    }
}

static void law_param_names(ema_tire_damping_candidate *c, unsigned terms_mse)
{
    static const char *const ray[] = {"alpha_per_s", "beta_s"};
    static const char *const cau[] = {"a0_per_s", "a1_s", "a2_s3"};
    for (int j = 0; j < EMA_TIRE_DAMPING_MAX_PAR; j++)
        c->term[j] = -1;
    switch (c->law) {
    case EMA_TIRE_LAW_UNIFORM: snprintf(c->param_name[0], sizeof c->param_name[0], "eta"); break;
    case EMA_TIRE_LAW_RAYLEIGH:
        for (int j = 0; j < 2; j++)
            snprintf(c->param_name[j], sizeof c->param_name[j], "%s", ray[j]);
        break;
    case EMA_TIRE_LAW_CAUGHEY:
        for (int j = 0; j < 3; j++)
            snprintf(c->param_name[j], sizeof c->param_name[j], "%s", cau[j]);
        break;
    default: {
        int k = 0;
        for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++)
            if ((terms_mse >> j) & 1u) {
                c->term[k] = j;
                snprintf(c->param_name[k], sizeof c->param_name[k], "eta_%s", term_names[j]);
                k++;
            }
    }
    }
}

static const char *fam_name(int f)
{
    return ema_tire_family_name((ema_tire_family)f);
}

static void write_evidence(ema_tire_damping_result *r)
{
    char *b = r->evidence;
    size_t cap = sizeof r->evidence, len = 0;
#define ADD(...)                                                                                   \
    do {                                                                                           \
        if (len < cap)                                                                             \
            len += (size_t)snprintf(b + len, cap - len, __VA_ARGS__);                              \
    } while (0)
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < r->n_modes; i++) {
        lo = fmin(lo, r->modes[i].damping_ratio);
        hi = fmax(hi, r->modes[i].damping_ratio);
    }
    ADD("The %zu measured damping ratios span %.2f..%.2f %%. ", r->n_modes, 100 * lo, 100 * hi);
    /* two modes of nearly one frequency with the most different damping: a law of the frequency
     * alone (proportional damping) gives them nearly one ratio */
    long pa = -1, pb = -1;
    double dz = 0.0;
    for (size_t i = 0; i < r->n_modes; i++)
        for (size_t j = i + 1; j < r->n_modes; j++) {
            double fi = r->modes[i].frequency_hz, fj = r->modes[j].frequency_hz;
            double d = fabs(r->modes[i].damping_ratio - r->modes[j].damping_ratio);
            if (fabs(fi - fj) <= 0.1 * fmin(fi, fj) && d > dz)
                dz = d, pa = (long)i, pb = (long)j;
        }
    if (pa >= 0 && dz >= 0.005) {
        const ema_tire_measured_mode *a = &r->modes[pa], *c = &r->modes[pb];
        ADD("The %s n = %d mode (%.1f Hz, %.2f %%) and the %s n = %d mode (%.1f Hz, %.2f %%) lie "
            "within %.0f %% in frequency but differ by %.2f points: proportional damping, a "
            "function of the frequency alone, cannot give both. ", fam_name(a->family), a->n,
            a->frequency_hz, 100 * a->damping_ratio, fam_name(c->family), c->n, c->frequency_hz,
            100 * c->damping_ratio,
            100 * fabs(a->frequency_hz - c->frequency_hz) / fmin(a->frequency_hz, c->frequency_hz),
            100 * dz);
    }
    const ema_tire_damping_candidate *ray = &r->cand[EMA_TIRE_LAW_RAYLEIGH];
    if (ray->ok)
        ADD("Rayleigh damping (alpha = %.4g 1/s, beta = %.4g s) leaves %.3f points RMS, %.3f at "
            "most. ", ray->value[0], ray->value[1], ray->rms_error_pts, ray->max_error_pts);
    if (r->best >= 0) {
        const ema_tire_damping_candidate *c = &r->cand[r->best];
        ADD("Named: %s (%d parameter%s, %.3f points RMS, %.3f at most, AICc %.1f",
            law_names[c->law], c->n_params, c->n_params == 1 ? "" : "s", c->rms_error_pts,
            c->max_error_pts, c->aicc);
        if (ray->ok && c != ray)
            ADD(", %+.1f against Rayleigh", c->aicc - ray->aicc);
        ADD(")");
        if (c->law == EMA_TIRE_LAW_MSE) {
            ADD(" with the strain energies of the %s model:",
                ema_tire_effect_name(r->model.effect));
            for (int j = 0; j < c->n_params; j++) {
                if (c->at_bound[j])
                    ADD("%s %s = 0 (at its bound)", j ? "," : "", c->param_name[j]);
                else
                    ADD("%s %s = %.3g +- %.2g", j ? "," : "", c->param_name[j], c->value[j],
                        c->std_error[j]);
            }
        }
        ADD(". ");
    }
    int nb = 0;
    for (size_t k = 0; k < r->n_candidates; k++) {
        const ema_tire_damping_candidate *c = &r->cand[k];
        for (int j = 0; c->ok && j < c->n_params; j++)
            if (c->at_bound[j]) {
                ADD("%s%s of %s", nb++ ? ", " : "At their bound 0: ", c->param_name[j],
                    law_names[c->law]);
            }
    }
    if (nb)
        ADD(". ");
    if (r->terms_without_energy) {
        int c = 0;
        ADD("No loss factor for");
        for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++)
            if ((r->terms_without_energy >> j) & 1u) {
                ema_tire_params q = r->model;
                ADD("%s %s = %.3g %s", c++ ? "," : "", term_names[j], *term_field(&q, j),
                    term_units[j]);
            }
        ADD(": %s less than %.2g %% of the strain energy of every mode.", c > 1 ? "they store" :
            "it stores", 100.0 * r->min_energy_fraction);
    }
    while (len > 0 && len < cap && b[len - 1] == ' ')
        b[--len] = '\0';
#undef ADD
}

ema_status ema_tire_damping_fit(const ema_tire_measured *meas, const ema_tire_params *model,
                                const ema_tire_damping_config *cfg,
                                ema_tire_damping_result **out, ema_error *err)
{
    *out = NULL;
    if (!meas || !model || !cfg)
        return ema_fail(err, EMA_EINVAL, "damping fit: NULL argument");
    if (cfg->laws == 0 || cfg->laws >= (1u << EMA_TIRE_LAW_COUNT) || !(cfg->aicc_margin >= 0) ||
        !(cfg->min_energy_fraction >= 0 && cfg->min_energy_fraction < 0.5) ||
        (cfg->n_segments != 0 &&
         (cfg->n_segments < 3 || cfg->n_segments > EMA_TIRE_MAX_SEGMENTS)))
        return ema_fail(err, EMA_EINVAL, "damping fit settings: expected at least one law, "
                        "aicc_margin >= 0, min_energy_fraction in [0, 0.5), n_segments 0 or "
                        "3..%d", EMA_TIRE_MAX_SEGMENTS);
    ema_status st = ema_tire_params_check(model, err);
    if (st) {
        ema_error_prefix(err, "damping fit: model");
        return st;
    }
    size_t m = 0;
    int nmax = cfg->n_segments > 0 ? cfg->n_segments / 2 : EMA_TIRE_MAX_N;
#define USABLE(mm)                                                                                 \
    (((mm)->family == EMA_TIRE_FAMILY_SAME || (mm)->family == EMA_TIRE_FAMILY_OPPOSITE) &&        \
     (mm)->n >= 0 && (mm)->n <= nmax && (mm)->frequency_hz > 0 &&                                  \
     isfinite((mm)->frequency_hz) && (mm)->damping_ratio >= 0 && (mm)->damping_ratio < 1)
    for (size_t i = 0; i < meas->n_modes; i++)
        m += USABLE(&meas->modes[i]);
    if (m < 3)
        return ema_fail(err, EMA_ENODATA, "%zu modes with a damping ratio, family and n: "
                        "expected at least 3", m);
    ema_tire_damping_result *r = ema_calloc(1, sizeof *r);
    double *A = NULL, *y = NULL;
    if (!r)
        return ema_fail(err, EMA_ENOMEM, "damping fit: out of memory");
    r->modes = ema_calloc(m, sizeof *r->modes);
    r->fraction = ema_calloc(m * EMA_TIRE_TERM_COUNT, sizeof *r->fraction);
    A = ema_calloc(m * EMA_TIRE_DAMPING_MAX_PAR, sizeof *A);
    y = ema_calloc(m, sizeof *y);
    if (!r->modes || !r->fraction || !A || !y) {
        st = ema_fail(err, EMA_ENOMEM, "damping fit: out of memory");
        goto done;
    }
    m = 0;
    for (size_t i = 0; i < meas->n_modes; i++)
        if (USABLE(&meas->modes[i]))
            r->modes[m++] = meas->modes[i];
#undef USABLE
    r->n_modes = m;
    r->model = *model;
    r->n_segments = cfg->n_segments;
    r->aicc_margin = cfg->aicc_margin;
    r->min_energy_fraction = cfg->min_energy_fraction;
    r->terms = ema_tire_energy_terms(model);
    r->terms_without_energy = r->terms;
    for (size_t i = 0; i < m; i++) {
        ema_tire_mode_energy e;
        if ((st = ema_tire_mode_energy_compute(model, cfg->n_segments, r->modes[i].family,
                                               r->modes[i].n, EMA_TIRE_ENERGY_AUTO, &e, err))) {
            ema_error_prefix(err, "damping fit: strain energy");
            goto done;
        }
        for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++) {
            r->fraction[i * EMA_TIRE_TERM_COUNT + j] = e.fraction[j];
            if (e.fraction[j] >= cfg->min_energy_fraction && e.fraction[j] > 0)
                r->terms_without_energy &= ~(1u << j);
        }
        y[i] = 100.0 * r->modes[i].damping_ratio;
    }
    unsigned terms_mse = r->terms & ~r->terms_without_energy;
    r->n_candidates = EMA_TIRE_LAW_COUNT;
    r->best = -1;
    for (int law = 0; law < EMA_TIRE_LAW_COUNT; law++) {
        ema_tire_damping_candidate *c = &r->cand[law];
        c->law = (ema_tire_damping_law)law;
        c->rms_error_pts = c->max_error_pts = c->aicc = c->bic = c->cv_rms_error_pts = NAN;
        c->predicted = ema_calloc(m, sizeof *c->predicted);
        c->error_pts = ema_calloc(m, sizeof *c->error_pts);
        if (!c->predicted || !c->error_pts) {
            st = ema_fail(err, EMA_ENOMEM, "damping fit: out of memory");
            goto done;
        }
        law_param_names(c, terms_mse);
        int k = 0;
        for (size_t i = 0; i < m; i++) {
            double basis[EMA_TIRE_DAMPING_MAX_PAR];
            k = law_basis(law, r->modes[i].frequency_hz, r->fraction + i * EMA_TIRE_TERM_COUNT,
                          terms_mse, basis);
            for (int j = 0; j < k; j++)
                A[i + (size_t)j * m] = 100.0 * basis[j];
        }
        c->n_params = k;
        for (size_t i = 0; i < m; i++)
            c->predicted[i] = c->error_pts[i] = NAN;
        for (int j = 0; j < EMA_TIRE_DAMPING_MAX_PAR; j++)
            c->value[j] = c->std_error[j] = NAN;
        if (!((cfg->laws >> law) & 1u) || k == 0 || m < (size_t)k + 2)
            continue;
        ls_fit f;
        if (nnls(A, m, k, y, -1, &f)) {
            st = ema_fail(err, EMA_ENOMEM, "damping fit: out of memory");
            goto done;
        }
        int kf = n_bits(f.set);
        double s2 = (double)m > kf ? f.rss / ((double)m - kf) : NAN;
        for (int j = 0; j < k; j++) {
            c->value[j] = f.x[j];
            c->at_bound[j] = !((f.set >> j) & 1u);
            c->std_error[j] = c->at_bound[j] ? NAN : sqrt(s2 * f.var[j]);
        }
        double mx = 0.0;
        for (size_t i = 0; i < m; i++) {
            double pr = 0.0;
            for (int j = 0; j < k; j++)
                pr += A[i + (size_t)j * m] * f.x[j];
            c->predicted[i] = pr / 100.0;
            c->error_pts[i] = pr - y[i];
            mx = fmax(mx, fabs(c->error_pts[i]));
        }
        c->rss_pts2 = f.rss;
        c->rms_error_pts = sqrt(f.rss / (double)m);
        c->max_error_pts = mx;
        double ll = (double)m * log(fmax(f.rss, 1e-300) / (double)m);
        c->aicc = ll + 2.0 * k + 2.0 * k * (k + 1.0) / ((double)m - k - 1.0);
        c->bic = ll + k * log((double)m);
        /* leave one mode out */
        double cv = 0.0;
        for (size_t i = 0; i < m; i++) {
            ls_fit g;
            if (nnls(A, m, k, y, (long)i, &g)) {
                st = ema_fail(err, EMA_ENOMEM, "damping fit: out of memory");
                goto done;
            }
            double pr = 0.0;
            for (int j = 0; j < k; j++)
                pr += A[i + (size_t)j * m] * g.x[j];
            cv += (pr - y[i]) * (pr - y[i]);
        }
        c->cv_rms_error_pts = sqrt(cv / (double)m);
        c->ok = 1;
    }
    /* the lowest AICc, unless a law with fewer parameters is within the margin of it */
    int lowest = -1;
    for (int k = 0; k < EMA_TIRE_LAW_COUNT; k++)
        if (r->cand[k].ok && (lowest < 0 || r->cand[k].aicc < r->cand[lowest].aicc))
            lowest = k;
    r->best = lowest;
    for (int k = 0; lowest >= 0 && k < EMA_TIRE_LAW_COUNT; k++) {
        const ema_tire_damping_candidate *c = &r->cand[k], *b = &r->cand[r->best];
        if (c->ok && c->aicc <= r->cand[lowest].aicc + cfg->aicc_margin &&
            (c->n_params < b->n_params || (c->n_params == b->n_params && c->aicc < b->aicc)))
            r->best = k;
    }
    write_evidence(r);
    *out = r;
    r = NULL;
done:
    free(A);
    free(y);
    ema_tire_damping_result_free(r);
    return st;
}

double ema_tire_damping_predict(const ema_tire_damping_result *r, int k, int family, int n)
{
    if (!r || k < 0 || k >= (int)r->n_candidates || !r->cand[k].ok)
        return NAN;
    const ema_tire_damping_candidate *c = &r->cand[k];
    ema_tire_mode_energy e;
    if (ema_tire_mode_energy_compute(&r->model, r->n_segments, family, n, EMA_TIRE_ENERGY_AUTO,
                                     &e, NULL))
        return NAN;
    double basis[EMA_TIRE_DAMPING_MAX_PAR];
    unsigned terms_mse = r->terms & ~r->terms_without_energy;
    int kk = law_basis(c->law, sqrt(fmax(e.omega2, 0.0)) / (2.0 * M_PI), e.fraction, terms_mse,
                       basis);
    if (kk != c->n_params || (c->law != EMA_TIRE_LAW_UNIFORM && c->law != EMA_TIRE_LAW_MSE &&
                              !(e.omega2 > 0)))
        return NAN;
    double z = 0.0;
    for (int j = 0; j < kk; j++)
        z += c->value[j] * basis[j];
    return z;
}

ema_status ema_tire_damping_apply(const ema_tire_damping_result *r, int k, ema_tire_params *p,
                                  ema_error *err)
{
    if (!r || !p || k < 0 || k >= (int)r->n_candidates || !r->cand[k].ok)
        return ema_fail(err, EMA_EINVAL, "damping law %d: not fitted", k);
    const ema_tire_damping_candidate *c = &r->cand[k];
    if (c->law == EMA_TIRE_LAW_RAYLEIGH) {
        p->damping = EMA_TIRE_DAMPING_RAYLEIGH;
        p->alpha_per_s = c->value[0];
        p->beta_s = c->value[1];
        return EMA_OK;
    }
    ema_tire_params q = *p;
    int nmax = r->n_segments > 0 ? r->n_segments / 2 : EMA_TIRE_MAX_N;
    double sum = 0.0;
    int cnt = 0;
    for (int n = 0; n <= EMA_TIRE_MAX_N; n++)
        for (int f = 0; f < 2; f++) {
            double z = -1.0;
            if (n <= nmax) {
                z = ema_tire_damping_predict(r, k, f, n);
                if (!(z >= 0 && z < 1))
                    return ema_fail(err, EMA_EINVAL, "%s: the %s n = %d mode gets a damping "
                                    "ratio %g: expected [0, 1)", law_names[c->law], fam_name(f),
                                    n, z);
                sum += z;
                cnt++;
            }
            (f ? q.zeta_opposite : q.zeta_same)[n] = z;
        }
    q.damping = EMA_TIRE_DAMPING_MODAL;
    q.zeta0 = sum / cnt;
    *p = q;
    return EMA_OK;
}
