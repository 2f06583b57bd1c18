/* Screening of FRF sets: zero, constant and noise-floor FRFs (docs/modal.md, "Dead and
 * noise-floor FRFs"). */
#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ema/screen.h"
#include "internal.h"
#include "modal_private.h"

#define TWO_PI 6.283185307179586476925286766559

ema_screen_config ema_screen_config_default(void)
{
    ema_screen_config c;
    c.max_roughness = 0.5;
    c.min_coherence = 0.5;
    return c;
}

const char *ema_frf_verdict_name(ema_frf_verdict v)
{
    switch (v) {
    case EMA_FRF_LIVE: return "live";
    case EMA_FRF_ZERO: return "zero";
    case EMA_FRF_CONSTANT: return "constant";
    case EMA_FRF_NOISE: return "noise";
    }
    return "?";
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Median of v[0..n-1] (reorders v); n >= 1. */
static double median(double *v, size_t n)
{
    qsort(v, n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Ratio E|N[k+1] - 2 N[k] + N[k-1]|^2 / E|N[k]|^2 of white noise seen through an exponential
 * window exp(-t/tau) on blocks of T = 1/df: lines j apart are correlated by
 * r_j = int w^2 e^{-2 pi i j t/T} / int w^2 = a / (a + 2 pi i j), a = 2 T / tau. */
static double noise_ratio(double tau_s, double df_hz)
{
    if (!(tau_s > 0) || !(df_hz > 0))
        return 6.0;
    double a = 2.0 / (tau_s * df_hz);
    double complex r1 = a / (a + I * TWO_PI), r2 = a / (a + 2 * I * TWO_PI);
    return 6.0 - 8.0 * creal(r1) + 2.0 * creal(r2);
}

ema_status ema_screen_frfs(const ema_frf_set *set, const double *band_hz,
                           const ema_screen_config *cfg, ema_screen_entry *out, ema_error *err)
{
    ema_screen_config c = cfg ? *cfg : ema_screen_config_default();
    if (!(c.max_roughness > 0 && c.max_roughness <= 10) ||
        !(c.min_coherence >= 0 && c.min_coherence <= 1))
        return ema_fail(err, EMA_EINVAL,
                        "screening limits: roughness %g, coherence %g: expected (0, 10] and "
                        "[0, 1]",
                        c.max_roughness, c.min_coherence);
    size_t k0, n;
    ema_status st = ema_modal_band_lines(set, band_hz, 1, &k0, &n, err);
    if (st)
        return st;
    const size_t nl = set->n_freq, nf = set->n_frf;
    double *a = ema_calloc(n, sizeof *a), *b = ema_calloc(n, sizeof *b);
    double *rms = ema_calloc(nf, sizeof *rms);
    if (!a || !b || !rms) {
        free(a), free(b), free(rms);
        return ema_fail(err, EMA_ENOMEM, "FRF screening: out of memory");
    }
    const double r0 = noise_ratio(set->exp_window_tau_s, set->df_hz);
    double set_max = 0;
    for (size_t i = 0; i < nf; i++)
        for (size_t k = 0; k < n; k++) {
            double m = cabs(set->h[k0 + k + i * nl]);
            if (isfinite(m) && m > set_max)
                set_max = m;
        }
    for (size_t i = 0; i < nf; i++) {
        const double complex *h = set->h + k0 + i * nl;
        ema_screen_entry *e = &out[i];
        e->verdict = EMA_FRF_LIVE;
        e->roughness = NAN;
        e->median_coherence = NAN;
        double hmax = 0, s2 = 0;
        for (size_t k = 0; k < n; k++) {
            double m = cabs(h[k]);
            if (isfinite(m)) {
                s2 += m * m;
                if (m > hmax)
                    hmax = m;
            }
        }
        rms[i] = sqrt(s2 / (double)n);
        if (!(hmax > 1e-12 * set_max) || hmax == 0) {
            e->verdict = EMA_FRF_ZERO;
            continue;
        }
        double dev = 0;
        for (size_t k = 1; k < n; k++)
            dev = fmax(dev, cabs(h[k] - h[0]));
        if (dev <= 1e-9 * hmax) {
            e->verdict = EMA_FRF_CONSTANT;
            continue;
        }
        if (n >= 8) {
            size_t na = 0, nb = 0;
            for (size_t k = 0; k < n; k++) {
                double complex v = h[k];
                a[na++] = creal(v * conj(v));
                if (k + 2 < n) {
                    double complex d = h[k + 2] - 2.0 * h[k + 1] + h[k];
                    b[nb++] = creal(d * conj(d));
                }
            }
            double ma = median(a, na), mb = median(b, nb);
            e->roughness = ma > 0 ? mb / (r0 * ma) : INFINITY;
            if (e->roughness > c.max_roughness)
                e->verdict = EMA_FRF_NOISE;
        }
        if (set->coherence) {
            const double *g = set->coherence + k0 + i * nl;
            int varies = 0;
            for (size_t k = 0; k < n; k++) {
                a[k] = isfinite(g[k]) ? g[k] : 0;
                varies |= a[k] < 1 - 1e-9;
            }
            if (varies) {
                e->median_coherence = median(a, n);
                if (e->median_coherence < c.min_coherence)
                    e->verdict = EMA_FRF_NOISE;
            }
        }
    }
    for (size_t i = 0; i < nf; i++) {
        double best = 0;
        for (size_t j = 0; j < nf; j++)
            if (set->ref_node[j] == set->ref_node[i] && set->ref_dir[j] == set->ref_dir[i] &&
                rms[j] > best)
                best = rms[j];
        out[i].level_db = rms[i] > 0 && best > 0 ? 20 * log10(rms[i] / best) : -INFINITY;
    }
    free(a), free(b), free(rms);
    return EMA_OK;
}

ema_status ema_frf_set_subset(const ema_frf_set *set, const unsigned char *keep,
                              ema_frf_set **out, ema_error *err)
{
    *out = NULL;
    size_t m = 0;
    for (size_t i = 0; i < set->n_frf; i++)
        m += keep[i] != 0;
    if (m == 0)
        return ema_fail(err, EMA_EINVAL, "no FRF left of %zu", set->n_frf);
    ema_frf_set *s;
    ema_status st = ema_frf_set_alloc(&s, set->n_freq, m, set->coherence != NULL, err);
    if (st)
        return st;
    s->f0_hz = set->f0_hz;
    s->df_hz = set->df_hz;
    s->type = set->type;
    s->exp_window_tau_s = set->exp_window_tau_s;
    const size_t nl = set->n_freq;
    for (size_t i = 0, j = 0; i < set->n_frf; i++) {
        if (!keep[i])
            continue;
        memcpy(s->h + j * nl, set->h + i * nl, nl * sizeof *s->h);
        if (set->coherence)
            memcpy(s->coherence + j * nl, set->coherence + i * nl, nl * sizeof *s->coherence);
        s->resp_node[j] = set->resp_node[i];
        s->resp_dir[j] = set->resp_dir[i];
        s->ref_node[j] = set->ref_node[i];
        s->ref_dir[j] = set->ref_dir[i];
        j++;
    }
    if (set->n_points && (st = ema_frf_set_set_points(s, set->points, set->n_points, err))) {
        ema_frf_set_free(s);
        return st;
    }
    *out = s;
    return EMA_OK;
}
