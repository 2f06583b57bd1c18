/* Stabilization diagrams: building, classification over model orders, CSV output, automatic
 * (clustering) and manual pole selection, and the MAC / MPC / MPD indicators. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ema/io.h"
#include "ema/modal.h"
#include "internal.h"
#include "modal_private.h"

#define TWO_PI 6.283185307179586

ema_modal_config ema_modal_config_default(void)
{
    ema_modal_config c;
    memset(&c, 0, sizeof c);
    c.order_min = 2;
    c.order_max = 60;
    c.order_step = 1;
    c.ir_fraction = 0.5;
    c.ir_skip = 6;
    c.max_virtual = 24;
    c.polyreference = 1;
    c.max_damping = 0.25;
    c.tol_freq = 0.01;
    c.tol_damp = 0.05;
    c.tol_mac = 0.98;
    c.plscf_dimension = EMA_PLSCF_DIM_LARGER;
    c.plscf_weighting = EMA_PLSCF_WEIGHT_UNIT;
    return c;
}

ema_select_config ema_select_config_default(void)
{
    ema_select_config c;
    c.min_class = EMA_POLE_FREQ_DAMP;
    c.min_stable = 1;
    c.cluster_tol = 0.002;
    c.min_fraction = 0.25;
    return c;
}

ema_status ema_modal_config_check(const ema_modal_config *c, ema_error *err)
{
    if (c->order_min < 1 || c->order_max < c->order_min || c->order_max > 2000)
        return ema_fail(err, EMA_EINVAL, "model orders %d..%d: expected 1 <= min <= max <= 2000",
                        c->order_min, c->order_max);
    if (c->order_step < 1)
        return ema_fail(err, EMA_EINVAL, "order step %d: expected >= 1", c->order_step);
    if (!(c->ir_fraction > 0 && c->ir_fraction <= 1))
        return ema_fail(err, EMA_EINVAL, "impulse-response fraction %g: expected in (0, 1]",
                        c->ir_fraction);
    if (c->ir_skip < 0 || c->max_virtual < 1)
        return ema_fail(err, EMA_EINVAL, "ir_skip %d, max_virtual %d: expected >= 0 and >= 1",
                        c->ir_skip, c->max_virtual);
    if (!(c->max_damping > 0 && c->max_damping < 1))
        return ema_fail(err, EMA_EINVAL, "max_damping %g: expected in (0, 1)", c->max_damping);
    if (!(c->tol_freq > 0) || !(c->tol_damp > 0) || !(c->tol_mac >= 0 && c->tol_mac <= 1))
        return ema_fail(err, EMA_EINVAL,
                        "tolerances %g, %g, %g: expected frequency and damping > 0, MAC in [0, 1]",
                        c->tol_freq, c->tol_damp, c->tol_mac);
    if (c->plscf_dimension < EMA_PLSCF_DIM_LARGER || c->plscf_dimension > EMA_PLSCF_DIM_REFERENCES ||
        c->plscf_weighting < EMA_PLSCF_WEIGHT_UNIT || c->plscf_weighting > EMA_PLSCF_WEIGHT_COHERENCE)
        return ema_fail(err, EMA_EINVAL, "pLSCF dimension %d, weighting %d: expected 0..2 and 0..1",
                        c->plscf_dimension, c->plscf_weighting);
    return EMA_OK;
}

ema_status ema_modal_band_lines(const ema_frf_set *set, const double *band, size_t min_lines,
                                size_t *k0, size_t *n, ema_error *err)
{
    double lo = band ? band[0] : 0, hi = band ? band[1] : 0;
    if (!set || !set->h)
        return ema_fail(err, EMA_EINVAL, "no FRF set");
    if (lo == 0 && hi == 0) {
        lo = set->f0_hz;
        hi = ema_frf_set_freq(set, set->n_freq - 1);
    }
    if (!(lo >= 0) || !(hi > lo))
        return ema_fail(err, EMA_EINVAL, "band %g:%g Hz: expected 0 <= LO < HI", lo, hi);
    double eps = 1e-9 * set->df_hz;
    size_t a = SIZE_MAX, b = 0;
    for (size_t k = 0; k < set->n_freq; k++) {
        double f = ema_frf_set_freq(set, k);
        if (f <= 0 || f < lo - eps || f > hi + eps)
            continue;
        if (a == SIZE_MAX)
            a = k;
        b = k;
    }
    if (a == SIZE_MAX || b - a + 1 < min_lines)
        return ema_fail(err, EMA_EINVAL,
                        "band %g:%g Hz holds %zu lines above 0 Hz of the FRFs (%g to %g Hz): "
                        "expected at least %zu",
                        lo, hi, a == SIZE_MAX ? (size_t)0 : b - a + 1, set->f0_hz,
                        ema_frf_set_freq(set, set->n_freq - 1), min_lines);
    *k0 = a;
    *n = b - a + 1;
    return EMA_OK;
}

void ema_stab_diagram_free(ema_stab_diagram *d)
{
    if (!d)
        return;
    free(d->poles);
    free(d->vectors);
    free(d);
}

ema_status ema_diag_begin(ema_diag_builder *b, const char *method, const ema_frf_set *set,
                          const ema_modal_config *cfg, size_t k0, size_t n, size_t vec_len,
                          ema_error *err)
{
    b->cap = 0;
    b->d = ema_calloc(1, sizeof *b->d);
    if (!b->d)
        return ema_fail(err, EMA_ENOMEM, "stabilization diagram: out of memory");
    ema_strlcpy(b->d->method, method, sizeof b->d->method);
    b->d->band_hz[0] = ema_frf_set_freq(set, k0);
    b->d->band_hz[1] = ema_frf_set_freq(set, k0 + n - 1);
    b->d->order_min = cfg->order_min;
    b->d->order_max = cfg->order_max;
    b->d->order_step = cfg->order_step;
    b->d->vec_len = vec_len;
    return EMA_OK;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

ema_status ema_diag_push_order(ema_diag_builder *b, const ema_frf_set *set,
                               const ema_modal_config *cfg, int order, const double complex *lam,
                               const double complex *vec, size_t n, ema_error *err)
{
    ema_stab_diagram *d = b->d;
    d->n_orders++;
    if (d->order_max < order)
        d->order_max = order;
    /* Indices of the physical poles sorted by frequency: sort (frequency, index) pairs. */
    double *key = ema_calloc(2 * (n ? n : 1), sizeof *key);
    if (!key)
        return ema_fail(err, EMA_ENOMEM, "stabilization diagram: out of memory");
    size_t m = 0;
    /* Poles at the very edges of the band model the truncation there, not the structure. */
    double edge = 0.01 * (d->band_hz[1] - d->band_hz[0]);
    double flo = d->band_hz[0] + edge, fhi = d->band_hz[1] - edge;
    for (size_t j = 0; j < n; j++) {
        double complex lt = ema_modal_unwindow(lam[j], set->exp_window_tau_s);
        double fd = cimag(lam[j]) / TWO_PI, wn = cabs(lt);
        if (!isfinite(fd) || !isfinite(creal(lam[j])) || creal(lam[j]) >= 0 || wn <= 0)
            continue;
        double zeta = -creal(lt) / wn;
        if (fd < flo || fd > fhi || !(zeta > 0) || zeta > cfg->max_damping)
            continue;
        key[2 * m] = fd;
        key[2 * m + 1] = (double)j;
        m++;
    }
    qsort(key, m, 2 * sizeof *key, cmp_double);
    if (d->n_poles + m > b->cap) {
        size_t cap = 2 * b->cap + m + 64;
        ema_pole *p = realloc(d->poles, cap * sizeof *p);
        if (!p) {
            free(key);
            return ema_fail(err, EMA_ENOMEM, "stabilization diagram: out of memory");
        }
        d->poles = p;
        if (d->vec_len) {
            double complex *v = realloc(d->vectors, cap * d->vec_len * sizeof *v);
            if (!v) {
                free(key);
                return ema_fail(err, EMA_ENOMEM, "stabilization diagram: out of memory");
            }
            d->vectors = v;
        }
        b->cap = cap;
    }
    for (size_t i = 0; i < m; i++) {
        size_t j = (size_t)key[2 * i + 1];
        ema_pole *p = &d->poles[d->n_poles];
        double complex lt = ema_modal_unwindow(lam[j], set->exp_window_tau_s);
        p->order = order;
        p->lambda = lam[j];
        p->frequency_hz = cabs(lt) / TWO_PI;
        p->damping_ratio = -creal(lt) / cabs(lt);
        p->cls = EMA_POLE_NEW;
        p->mac_prev = NAN;
        p->harmonic = 0;
        if (d->vec_len) {
            double complex *dst = d->vectors + d->n_poles * d->vec_len;
            if (vec)
                memcpy(dst, vec + j * d->vec_len, d->vec_len * sizeof *dst);
            else
                memset(dst, 0, d->vec_len * sizeof *dst);
        }
        d->n_poles++;
    }
    free(key);
    return EMA_OK;
}

ema_status ema_diag_end(ema_diag_builder *b, const ema_modal_config *cfg, ema_stab_diagram **out,
                        ema_error *err)
{
    if (b->d->n_poles == 0) {
        ema_stab_diagram_free(b->d);
        b->d = NULL;
        return ema_fail(err, EMA_ENODATA, "no physical pole in the band at any model order");
    }
    ema_stab_classify(b->d, cfg);
    *out = b->d;
    b->d = NULL;
    return EMA_OK;
}

double ema_modal_mac(const double complex *a, const double complex *b, size_t n)
{
    double complex ab = 0;
    double aa = 0, bb = 0;
    for (size_t i = 0; i < n; i++) {
        ab += conj(a[i]) * b[i];
        aa += creal(a[i] * conj(a[i]));
        bb += creal(b[i] * conj(b[i]));
    }
    if (aa <= 0 || bb <= 0)
        return 0;
    double r = creal(ab * conj(ab)) / (aa * bb);
    return r > 1 ? 1 : r;
}

void ema_modal_mpc_mpd(const double complex *v, size_t n, double *mpc, double *mpd_deg)
{
    double sxx = 0, syy = 0, sxy = 0, wsum = 0;
    for (size_t i = 0; i < n; i++) {
        sxx += creal(v[i]) * creal(v[i]);
        syy += cimag(v[i]) * cimag(v[i]);
        sxy += creal(v[i]) * cimag(v[i]);
        wsum += cabs(v[i]);
    }
    double tr = sxx + syy;
    if (tr <= 0) {
        *mpc = NAN;
        *mpd_deg = NAN;
        return;
    }
    double disc = sqrt(0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy);
    *mpc = (2 * disc / tr) * (2 * disc / tr);
    if (*mpc > 1.0) /* rounding of a perfectly collinear shape */
        *mpc = 1.0;
    double th0 = 0.5 * atan2(2 * sxy, sxx - syy), acc = 0;
    for (size_t i = 0; i < n; i++) {
        double a = cabs(v[i]);
        if (a == 0)
            continue;
        double dev = fmod(fabs(carg(v[i]) - th0), M_PI);
        if (dev > M_PI / 2)
            dev = M_PI - dev;
        acc += a * dev;
    }
    *mpd_deg = acc / wsum * 180.0 / M_PI;
}

void ema_stab_classify(ema_stab_diagram *d, const ema_modal_config *cfg)
{
    ema_modal_config def = ema_modal_config_default();
    if (!cfg)
        cfg = &def;
    size_t prev_a = 0, prev_b = 0; /* poles of the previous order: [prev_a, prev_b) */
    size_t i = 0;
    int have_prev = 0;
    while (i < d->n_poles) {
        size_t a = i;
        int order = d->poles[i].order;
        while (i < d->n_poles && d->poles[i].order == order)
            i++;
        for (size_t j = a; j < i; j++) {
            ema_pole *p = &d->poles[j];
            p->cls = EMA_POLE_NEW;
            p->mac_prev = NAN;
            if (!have_prev)
                continue;
            size_t best = SIZE_MAX;
            double bd = INFINITY;
            for (size_t k = prev_a; k < prev_b; k++) {
                double dd = cabs(d->poles[k].lambda - p->lambda);
                if (dd < bd)
                    bd = dd, best = k;
            }
            if (best == SIZE_MAX)
                continue;
            const ema_pole *q = &d->poles[best];
            if (fabs(p->frequency_hz - q->frequency_hz) > cfg->tol_freq * q->frequency_hz)
                continue;
            p->cls = EMA_POLE_FREQ;
            if (fabs(p->damping_ratio - q->damping_ratio) > cfg->tol_damp * q->damping_ratio)
                continue;
            p->cls = EMA_POLE_FREQ_DAMP;
            if (d->vec_len) {
                p->mac_prev = ema_modal_mac(d->vectors + j * d->vec_len,
                                            d->vectors + best * d->vec_len, d->vec_len);
                if (p->mac_prev >= cfg->tol_mac)
                    p->cls = EMA_POLE_STABLE;
            }
        }
        prev_a = a;
        prev_b = i;
        have_prev = 1;
    }
}

static const char *const class_names[] = {"new", "freq", "freq+damp", "stable"};

const char *ema_pole_class_name(int cls)
{
    return cls >= 0 && cls <= 3 ? class_names[cls] : "unknown";
}

ema_status ema_stab_write_csv(const ema_stab_diagram *d, const char *path, ema_error *err)
{
    ema_outfile of;
    ema_status st = ema_outfile_open(&of, path, err);
    if (st)
        return st;
    int harm = 0;
    for (size_t i = 0; i < d->n_poles && !harm; i++)
        harm = d->poles[i].harmonic != 0;
    fprintf(of.fp, "order,frequency_hz,damping_ratio,class,mac_prev%s\n",
            harm ? ",wavenumber,pattern" : "");
    for (size_t i = 0; i < d->n_poles; i++) {
        const ema_pole *p = &d->poles[i];
        fprintf(of.fp, "%d,%.9g,%.9g,%s,", p->order, p->frequency_hz, p->damping_ratio,
                ema_pole_class_name(p->cls));
        if (!isnan(p->mac_prev))
            fprintf(of.fp, "%.6f", p->mac_prev);
        if (harm && p->harmonic)
            fprintf(of.fp, ",%d,%s", abs(p->harmonic) - 1, p->harmonic > 0 ? "cos" : "sin");
        else if (harm)
            fprintf(of.fp, ",,");
        fprintf(of.fp, "\n");
    }
    return ema_outfile_commit(&of, err);
}

static int cmp_pole_freq(const void *a, const void *b)
{
    const ema_pole *x = *(const ema_pole *const *)a, *y = *(const ema_pole *const *)b;
    return (x->frequency_hz > y->frequency_hz) - (x->frequency_hz < y->frequency_hz);
}

static double median(double *v, size_t n)
{
    qsort(v, n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Clusters of poles of at least class min_class; appends representatives to lam. Poles are
 * taken in order of frequency; each joins the cluster whose current centre (mean pole) is
 * nearest, when |lambda - centre| <= cluster_tol |centre| (a distance in the complex plane, so
 * that frequency and damping both count), else it starts a new cluster. */
static ema_status select_clusters(const ema_stab_diagram *d, const ema_select_config *c,
                                  int min_class, size_t min_stable, double complex *lam,
                                  size_t *n_out)
{
    size_t n = 0, np = d->n_poles ? d->n_poles : 1;
    *n_out = 0;
    const ema_pole **p = ema_calloc(np, sizeof *p);
    double *re = ema_calloc(2 * np, sizeof *re);
    size_t *of = ema_calloc(np, sizeof *of), *cnt = ema_calloc(np, sizeof *cnt);
    double complex *sum = ema_calloc(np, sizeof *sum);
    unsigned char *seen = ema_calloc((size_t)d->order_max + 2, 1);
    ema_status st = EMA_OK;
    if (!p || !re || !seen || !of || !cnt || !sum) {
        st = EMA_ENOMEM;
        goto done;
    }
    double *im = re + np;
    for (size_t i = 0; i < d->n_poles; i++)
        if (d->poles[i].cls >= min_class)
            p[n++] = &d->poles[i];
    qsort(p, n, sizeof *p, cmp_pole_freq);
    size_t nc = 0, first_open = 0;
    for (size_t i = 0; i < n; i++) {
        double complex l = p[i]->lambda;
        size_t best = SIZE_MAX;
        double bd = INFINITY;
        for (size_t k = first_open; k < nc; k++) {
            double complex ctr = sum[k] / (double)cnt[k];
            double dd = cabs(l - ctr);
            if (dd <= c->cluster_tol * cabs(ctr) && dd < bd)
                bd = dd, best = k;
        }
        /* Clusters far below the current frequency can no longer be reached. */
        while (first_open < nc &&
               cimag(sum[first_open]) / (double)cnt[first_open] <
                   cimag(l) * (1 - 4 * c->cluster_tol - 0.5))
            first_open++;
        if (best == SIZE_MAX) {
            best = nc++;
            sum[best] = 0;
            cnt[best] = 0;
        }
        sum[best] += l;
        cnt[best]++;
        of[i] = best;
    }
    /* Orders counted: the upper half of those computed (a pole that stands for two close
     * modes at low orders is gone once the order resolves them; a mode's poles persist). */
    int o_half = INT32_MAX;
    {
        size_t seen_n = 0, half = (d->n_orders + 1) / 2;
        memset(seen, 0, (size_t)d->order_max + 2);
        for (size_t i = 0; i < d->n_poles; i++) {
            int o = d->poles[i].order;
            if (o >= 0 && o <= d->order_max + 1)
                seen[o] = 1;
        }
        for (int o = d->order_max + 1; o >= 0 && seen_n < half; o--)
            if (seen[o])
                seen_n++, o_half = o;
    }
    size_t need = (size_t)ceil(c->min_fraction * (double)((d->n_orders + 1) / 2) - 1e-9);
    if (need < 1)
        need = 1;
    for (size_t k = 0; k < nc; k++) {
        memset(seen, 0, (size_t)d->order_max + 2);
        size_t orders = 0, m = 0, stable = 0;
        for (size_t j = 0; j < n; j++) {
            if (of[j] != k)
                continue;
            stable += p[j]->cls == EMA_POLE_STABLE;
            int o = p[j]->order;
            if (o >= o_half && o <= d->order_max + 1 && !seen[o])
                seen[o] = 1, orders++;
            re[m] = creal(p[j]->lambda);
            im[m] = cimag(p[j]->lambda);
            m++;
        }
        if (orders >= need && stable >= min_stable)
            lam[(*n_out)++] = median(re, m) + I * median(im, m);
    }
    /* Representatives in order of frequency. */
    for (size_t i = 1; i < *n_out; i++)
        for (size_t j = i; j > 0 && cimag(lam[j]) < cimag(lam[j - 1]); j--) {
            double complex t = lam[j];
            lam[j] = lam[j - 1];
            lam[j - 1] = t;
        }
done:
    free(p), free(re), free(seen), free(of), free(cnt), free(sum);
    return st;
}

ema_status ema_stab_select(const ema_stab_diagram *d, const ema_select_config *cfg,
                           double complex **lambda, size_t *n_out, ema_error *err)
{
    ema_select_config def = ema_select_config_default();
    if (!cfg)
        cfg = &def;
    *lambda = NULL;
    *n_out = 0;
    if (cfg->min_class < EMA_POLE_NEW || cfg->min_class > EMA_POLE_STABLE || cfg->min_stable < 0)
        return ema_fail(err, EMA_EINVAL, "selection: min_class %d, min_stable %d: expected 0..3 "
                        "and >= 0", cfg->min_class, cfg->min_stable);
    if (!(cfg->cluster_tol > 0) || !(cfg->min_fraction > 0 && cfg->min_fraction <= 1))
        return ema_fail(err, EMA_EINVAL, "selection: cluster_tol %g, min_fraction %g: expected "
                        "> 0 and in (0, 1]", cfg->cluster_tol, cfg->min_fraction);
    double complex *lam = ema_calloc(d->n_poles ? d->n_poles : 1, sizeof *lam);
    if (!lam)
        return ema_fail(err, EMA_ENOMEM, "pole selection: out of memory");
    size_t n = 0;
    /* With the requirement of stable poles first; without it when that leaves nothing. */
    for (int pass = 0; pass < 2 && n == 0; pass++) {
        size_t ms = pass == 0 ? (size_t)cfg->min_stable : 0;
        if (pass == 1 && cfg->min_stable == 0)
            break;
        if (select_clusters(d, cfg, cfg->min_class, ms, lam, &n)) {
            free(lam);
            return ema_fail(err, EMA_ENOMEM, "pole selection: out of memory");
        }
    }
    if (n == 0) {
        free(lam);
        return ema_fail(err, EMA_ENODATA, "no cluster of stable poles in %zu orders (%g to %g Hz)",
                        d->n_orders, d->band_hz[0], d->band_hz[1]);
    }
    *lambda = lam;
    *n_out = n;
    return EMA_OK;
}

ema_status ema_stab_pick(const ema_stab_diagram *d, const double *freqs_hz, size_t n,
                         double complex *lambda, ema_error *err)
{
    for (size_t k = 0; k < n; k++) {
        double f = freqs_hz[k];
        const ema_pole *best = NULL;
        for (size_t i = 0; i < d->n_poles; i++) {
            const ema_pole *p = &d->poles[i];
            if (fabs(p->frequency_hz - f) > 0.05 * f)
                continue;
            if (!best || p->cls > best->cls ||
                (p->cls == best->cls && (p->order > best->order ||
                                         (p->order == best->order &&
                                          fabs(p->frequency_hz - f) < fabs(best->frequency_hz - f)))))
                best = p;
        }
        if (!best)
            return ema_fail(err, EMA_ENODATA, "--select %g Hz: no pole within 5 %% of it", f);
        lambda[k] = best->lambda;
    }
    return EMA_OK;
}
