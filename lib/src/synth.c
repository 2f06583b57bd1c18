/* FRF synthesis from mode sets, and the fit error (relative L2, FRAC) against measured FRFs. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ema/modal.h"
#include "internal.h"
#include "modal_private.h"

#define TWO_PI 6.283185307179586

static long find_dof(const ema_mode_set *m, int node, int dir)
{
    for (size_t j = 0; j < m->n_dof; j++)
        if (m->dof_node[j] == node && m->dof_dir[j] == dir)
            return (long)j;
    return -1;
}

ema_status ema_synth_frf(const ema_mode_set *modes, const int *use, const ema_frf_set *tmpl,
                         const double *lower, const double *upper, ema_frf_set **out,
                         ema_error *err)
{
    *out = NULL;
    int mass = strcmp(modes->scaling, "mass-normalised") == 0;
    if (!mass && strcmp(modes->scaling, "unity-modal-a") != 0)
        return ema_fail(err, EMA_EINVAL,
                        "mode shapes scaled \"%s\": expected mass-normalised or unity-modal-a "
                        "for absolute FRFs", modes->scaling);
    long *ri = ema_calloc(2 * tmpl->n_frf, sizeof *ri);
    if (!ri)
        return ema_fail(err, EMA_ENOMEM, "synthesis: out of memory");
    for (size_t i = 0; i < tmpl->n_frf; i++) {
        ri[2 * i] = find_dof(modes, tmpl->resp_node[i], tmpl->resp_dir[i]);
        ri[2 * i + 1] = find_dof(modes, tmpl->ref_node[i], tmpl->ref_dir[i]);
        if (ri[2 * i] < 0 || ri[2 * i + 1] < 0) {
            int bad = ri[2 * i] < 0;
            ema_status st = ema_fail(err, EMA_EDIM, "FRF %zu: %s node %d %s is not a DOF of the "
                                     "modes", i + 1, bad ? "response" : "reference",
                                     bad ? tmpl->resp_node[i] : tmpl->ref_node[i],
                                     ema_direction_name(bad ? tmpl->resp_dir[i] : tmpl->ref_dir[i]));
            free(ri);
            return st;
        }
    }
    ema_frf_set *s = NULL;
    ema_status st = ema_frf_set_alloc(&s, tmpl->n_freq, tmpl->n_frf, 0, err);
    if (st) {
        free(ri);
        return st;
    }
    s->f0_hz = tmpl->f0_hz;
    s->df_hz = tmpl->df_hz;
    s->type = tmpl->type;
    s->exp_window_tau_s = tmpl->exp_window_tau_s;
    memcpy(s->resp_node, tmpl->resp_node, tmpl->n_frf * sizeof(int));
    memcpy(s->resp_dir, tmpl->resp_dir, tmpl->n_frf * sizeof(int));
    memcpy(s->ref_node, tmpl->ref_node, tmpl->n_frf * sizeof(int));
    memcpy(s->ref_dir, tmpl->ref_dir, tmpl->n_frf * sizeof(int));
    if (tmpl->n_points && (st = ema_frf_set_set_points(s, tmpl->points, tmpl->n_points, err))) {
        free(ri);
        ema_frf_set_free(s);
        return st;
    }
    const int q = ema_modal_q(tmpl->type);
    for (size_t r = 0; r < modes->n_modes; r++) {
        if (use && !use[r])
            continue;
        const ema_mode *md = &modes->modes[r];
        double wn = TWO_PI * md->frequency_hz, z = md->damping_ratio;
        double complex lam = -z * wn + I * wn * sqrt(1 - z * z);
        double wd = cimag(lam);
        if (tmpl->exp_window_tau_s > 0)
            lam -= 1.0 / tmpl->exp_window_tau_s;
        for (size_t i = 0; i < tmpl->n_frf; i++) {
            double complex R = md->shape[ri[2 * i]] * md->shape[ri[2 * i + 1]];
            if (mass)
                R /= 2 * I * wd;
            for (size_t k = 0; k < tmpl->n_freq; k++) {
                double w = TWO_PI * ema_frf_set_freq(tmpl, k);
                double complex iw = I * w;
                s->h[k + i * tmpl->n_freq] += R / (iw - lam) + conj(R) / (iw - conj(lam));
            }
        }
    }
    for (size_t i = 0; i < tmpl->n_frf; i++)
        for (size_t k = 0; k < tmpl->n_freq; k++) {
            double w = TWO_PI * ema_frf_set_freq(tmpl, k);
            double complex iw = I * w, g = 1, *h = &s->h[k + i * tmpl->n_freq];
            if (w > 0 && lower)
                *h += lower[i] / (iw * iw);
            if (upper)
                *h += upper[i];
            for (int e = 0; e < q; e++)
                g *= iw;
            *h *= g;
        }
    free(ri);
    *out = s;
    return EMA_OK;
}

ema_status ema_synth_error(const ema_frf_set *m, const ema_frf_set *s, size_t frf,
                           const double *band_hz, double *rel_l2, double *frac, ema_error *err)
{
    if (m->n_freq != s->n_freq || fabs(m->f0_hz - s->f0_hz) > 1e-9 * m->df_hz ||
        fabs(m->df_hz - s->df_hz) > 1e-12 * m->df_hz)
        return ema_fail(err, EMA_EDIM, "synthesised and measured FRFs have different axes");
    if (frf >= m->n_frf || frf >= s->n_frf)
        return ema_fail(err, EMA_EINVAL, "FRF %zu: out of range", frf + 1);
    size_t k0, n;
    ema_status st = ema_modal_band_lines(m, band_hz, 1, &k0, &n, err);
    if (st)
        return st;
    const double complex *a = m->h + frf * m->n_freq, *b = s->h + frf * s->n_freq;
    double e2 = 0, m2 = 0, s2 = 0;
    double complex ms = 0;
    for (size_t k = k0; k < k0 + n; k++) {
        double complex d = b[k] - a[k];
        e2 += creal(d * conj(d));
        m2 += creal(a[k] * conj(a[k]));
        s2 += creal(b[k] * conj(b[k]));
        ms += conj(a[k]) * b[k];
    }
    if (m2 <= 0)
        return ema_fail(err, EMA_EINVAL, "FRF %zu is zero in the band", frf + 1);
    *rel_l2 = sqrt(e2 / m2);
    *frac = s2 > 0 ? creal(ms * conj(ms)) / (m2 * s2) : 0;
    return EMA_OK;
}

ema_status ema_synth_fit_residuals(const ema_frf_set *m, const ema_frf_set *s,
                                   const double *band_hz, double *lower, double *upper,
                                   ema_error *err)
{
    if (m->n_freq != s->n_freq || m->n_frf != s->n_frf || m->type != s->type ||
        fabs(m->f0_hz - s->f0_hz) > 1e-9 * m->df_hz || fabs(m->df_hz - s->df_hz) > 1e-12 * m->df_hz)
        return ema_fail(err, EMA_EDIM, "residuals: synthesised and measured FRFs differ in "
                        "axis, count or type");
    size_t k0, n;
    ema_status st = ema_modal_band_lines(m, band_hz, 2, &k0, &n, err);
    if (st)
        return st;
    const int q = ema_modal_q(m->type);
    for (size_t i = 0; i < m->n_frf; i++) {
        /* least squares of the two real unknowns on the complex misfit:
         * d(w) = g(w) (L / (i w)^2 + U), g = (i w)^q */
        double a11 = 0, a12 = 0, a22 = 0, b1 = 0, b2 = 0;
        for (size_t k = k0; k < k0 + n; k++) {
            double w = TWO_PI * ema_frf_set_freq(m, k);
            double complex iw = I * w, g = 1;
            for (int e = 0; e < q; e++)
                g *= iw;
            double complex cl = g / (iw * iw), cu = g;
            double complex d = m->h[k + i * m->n_freq] - s->h[k + i * s->n_freq];
            a11 += creal(cl * conj(cl));
            a22 += creal(cu * conj(cu));
            a12 += creal(cl * conj(cu));
            b1 += creal(d * conj(cl));
            b2 += creal(d * conj(cu));
        }
        /* scaled 2 x 2 solve (the columns differ by w^-2 in size) */
        double s1 = sqrt(a11), s2 = sqrt(a22);
        double c12 = a12 / (s1 * s2), det = 1 - c12 * c12;
        if (!(s1 > 0 && s2 > 0) || !(det > 1e-12))
            return ema_fail(err, EMA_ESINGULAR, "residuals: FRF %zu: the band does not tell the "
                            "lower from the upper residual", i + 1);
        double y1 = b1 / s1, y2 = b2 / s2;
        lower[i] = (y1 - c12 * y2) / det / s1;
        upper[i] = (y2 - c12 * y1) / det / s2;
    }
    return EMA_OK;
}
