/* Circumferential wavenumber decomposition of ring FRFs and identification per harmonic. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ema/identify.h"
#include "ema/wavenumber.h"
#include "identify_private.h"
#include "internal.h"
#include "modal_private.h"

#define TWO_PI 6.283185307179586476925286766559

/* Angles on the ring must fall on theta_0 + 2 pi k / N within this, degrees. */
#define RING_TOL_DEG 0.01

void ema_wavenumber_split_free(ema_wavenumber_split *s)
{
    if (!s)
        return;
    for (size_t c = 0; c < s->n_channels; c++)
        ema_frf_set_free(s->channels[c].frf);
    free(s->channels);
    free(s->ring_node);
    free(s->ring_angle_rad);
    free(s->frf_index);
    free(s);
}

double ema_wavenumber_pattern(const ema_wavenumber_channel *c, double theta_rad)
{
    double a = c->n * theta_rad - c->phase_rad;
    return c->sine ? sin(a) : cos(a);
}

ema_wavenumber_config ema_wavenumber_config_default(void)
{
    ema_wavenumber_config c;
    c.plscf = 1;
    c.min_energy_ratio = 1e-3;
    c.residuals = 1;
    c.leak_ratio = 0.1;
    c.uncertainty = 1;
    return c;
}

/* Distinct (node, dir) DOFs of one side of the set: writes up to cap of them, returns the count. */
static size_t side_dofs(const ema_frf_set *set, int refs, int *node, int *dir, size_t cap)
{
    size_t n = 0;
    for (size_t i = 0; i < set->n_frf; i++) {
        int nd = refs ? set->ref_node[i] : set->resp_node[i];
        int dr = refs ? set->ref_dir[i] : set->resp_dir[i];
        size_t j;
        for (j = 0; j < n; j++)
            if (node[j] == nd && dir[j] == dr)
                break;
        if (j == n && n < cap)
            node[n] = nd, dir[n] = dr, n++;
    }
    return n;
}

/* Whether the nodes form a uniform ring; on failure writes why into msg. Fills angle_rad. */
static int is_ring(const ema_frf_set *set, const int *node, size_t n, double *angle_rad,
                   char *msg, size_t cap)
{
    if (n < 4) {
        snprintf(msg, cap, "%zu points: a ring needs at least 4", n);
        return 0;
    }
    unsigned char *used = ema_calloc(n, 1);
    if (!used) {
        snprintf(msg, cap, "out of memory");
        return 0;
    }
    double step = 360.0 / (double)n, a0 = 0;
    int ok = 1;
    for (size_t k = 0; k < n && ok; k++) {
        const ema_point *p = ema_frf_set_point(set, node[k]);
        if (!p || !isfinite(p->angle_deg) || fabs(p->angle_deg) > 1e6) {
            snprintf(msg, cap, "node %d has no angle in the points table", node[k]);
            ok = 0;
            break;
        }
        if (k == 0)
            a0 = p->angle_deg;
        double q = (p->angle_deg - a0) / step;
        double qr = round(q);
        long j = (long)qr % (long)n;
        if (j < 0)
            j += (long)n;
        if (fabs(q - qr) * step > RING_TOL_DEG || used[j]) {
            snprintf(msg, cap,
                     "node %d at %.4f deg: expected %.4f deg plus a multiple of %.4f deg not "
                     "taken by another of the %zu points",
                     node[k], p->angle_deg, a0, step, n);
            ok = 0;
            break;
        }
        used[j] = 1;
        angle_rad[k] = p->angle_deg * (TWO_PI / 360.0);
    }
    free(used);
    return ok;
}

ema_status ema_wavenumber_split_create(const ema_frf_set *set, ema_wavenumber_split **out,
                                       ema_error *err)
{
    *out = NULL;
    const size_t nf = set->n_frf, nl = set->n_freq;
    int *rn = ema_calloc(nf, sizeof *rn), *rd = ema_calloc(nf, sizeof *rd);
    int *sn = ema_calloc(nf, sizeof *sn), *sd = ema_calloc(nf, sizeof *sd);
    double *ang = ema_calloc(nf, sizeof *ang);
    ema_wavenumber_split *s = ema_calloc(1, sizeof *s);
    ema_status st = EMA_OK;
    if (!rn || !rd || !sn || !sd || !ang || !s) {
        st = ema_fail(err, EMA_ENOMEM, "wavenumber split: out of memory");
        goto done;
    }
    size_t n_ref = side_dofs(set, 1, rn, rd, nf), n_resp = side_dofs(set, 0, sn, sd, nf);
    if (n_ref * n_resp != nf) {
        st = ema_fail(err, EMA_EINVAL,
                      "%zu FRFs over %zu references and %zu responses: a wavenumber split needs "
                      "a complete responses x references grid, each pair once",
                      nf, n_ref, n_resp);
        goto done;
    }
    if (!set->points || set->n_points == 0) {
        st = ema_fail(err, EMA_EINVAL,
                      "no point angles: a wavenumber split needs the geometry (a campaign file)");
        goto done;
    }
    /* Which side is the ring: the references first when they are at least as many. */
    char why_ref[200] = "", why_resp[200] = "";
    int ring_ref;
    if (n_ref >= n_resp && is_ring(set, rn, n_ref, ang, why_ref, sizeof why_ref))
        ring_ref = 1;
    else if (is_ring(set, sn, n_resp, ang, why_resp, sizeof why_resp))
        ring_ref = 0;
    else if (n_ref < n_resp && is_ring(set, rn, n_ref, ang, why_ref, sizeof why_ref))
        ring_ref = 1;
    else {
        st = ema_fail(err, EMA_EINVAL,
                      "no ring of uniformly spaced points: references: %s; responses: %s",
                      why_ref[0] ? why_ref : "fewer than the responses",
                      why_resp[0] ? why_resp : "not tried");
        goto done;
    }
    const size_t N = ring_ref ? n_ref : n_resp, nfix = ring_ref ? n_resp : n_ref;
    const int *ringn = ring_ref ? rn : sn, *ringd = ring_ref ? rd : sd;
    const int *fixn = ring_ref ? sn : rn, *fixd = ring_ref ? sd : rd;
    s->n_ring = N;
    s->ring_is_ref = ring_ref;
    s->n_fixed = nfix;
    s->ring_node = ema_calloc(N, sizeof *s->ring_node);
    s->ring_angle_rad = ema_calloc(N, sizeof *s->ring_angle_rad);
    s->frf_index = ema_calloc(N * nfix, sizeof *s->frf_index);
    s->n_channels = N;
    s->channels = ema_calloc(N, sizeof *s->channels);
    if (!s->ring_node || !s->ring_angle_rad || !s->frf_index || !s->channels) {
        st = ema_fail(err, EMA_ENOMEM, "wavenumber split: out of memory");
        goto done;
    }
    memcpy(s->ring_node, ringn, N * sizeof *ringn);
    memcpy(s->ring_angle_rad, ang, N * sizeof *ang);
    /* Orientation: the first fixed DOF with an angle, else the ring's first point. */
    double theta0 = ang[0];
    s->ref_angle_rad = theta0;
    for (size_t f = 0; f < nfix; f++) {
        const ema_point *p = ema_frf_set_point(set, fixn[f]);
        if (p && isfinite(p->angle_deg) && fabs(p->angle_deg) <= 1e6) {
            s->ref_angle_rad = p->angle_deg * (TWO_PI / 360.0);
            break;
        }
    }
    unsigned char *seen = ema_calloc(N * nfix, 1);
    if (!seen) {
        st = ema_fail(err, EMA_ENOMEM, "wavenumber split: out of memory");
        goto done;
    }
    for (size_t i = 0; i < nf; i++) {
        int an = ring_ref ? set->ref_node[i] : set->resp_node[i];
        int ad = ring_ref ? set->ref_dir[i] : set->resp_dir[i];
        int bn = ring_ref ? set->resp_node[i] : set->ref_node[i];
        int bd = ring_ref ? set->resp_dir[i] : set->ref_dir[i];
        size_t k = 0, f = 0;
        while (ringn[k] != an || ringd[k] != ad)
            k++;
        while (fixn[f] != bn || fixd[f] != bd)
            f++;
        if (seen[f + k * nfix]++) {
            free(seen);
            st = ema_fail(err, EMA_EINVAL,
                          "FRF %zu: response %d and reference %d twice: a wavenumber split needs "
                          "a complete responses x references grid, each pair once",
                          i + 1, set->resp_node[i], set->ref_node[i]);
            goto done;
        }
        s->frf_index[f + k * nfix] = i;
    }
    free(seen);
    /* Channels: cos n = 0 .. N/2, then sin n = 1 .. (N-1)/2. */
    double e_max = 0;
    for (size_t c = 0; c < N; c++) {
        ema_wavenumber_channel *ch = &s->channels[c];
        size_t n_cos = N / 2 + 1;
        ch->n = c < n_cos ? (int)c : (int)(c - n_cos + 1);
        ch->sine = c >= n_cos;
        int nyquist = N % 2 == 0 && (size_t)ch->n * 2 == N;
        int edge = ch->n == 0 || nyquist;
        ch->phase_rad = ch->n * (nyquist ? theta0 : s->ref_angle_rad);
        double w = (edge ? 1.0 : 2.0) / (double)N;
        if ((st = ema_frf_set_alloc(&ch->frf, nl, nfix, 0, err)))
            goto done;
        ema_frf_set *o = ch->frf;
        o->f0_hz = set->f0_hz;
        o->df_hz = set->df_hz;
        o->type = set->type;
        o->exp_window_tau_s = set->exp_window_tau_s;
        double e = 0;
        for (size_t f = 0; f < nfix; f++) {
            o->resp_node[f] = fixn[f];
            o->resp_dir[f] = fixd[f];
            o->ref_node[f] = ringn[0];
            o->ref_dir[f] = ringd[0];
            double complex *dst = o->h + f * nl;
            for (size_t k = 0; k < N; k++) {
                double g = w * ema_wavenumber_pattern(ch, ang[k]);
                const double complex *src = set->h + s->frf_index[f + k * nfix] * nl;
                for (size_t l = 0; l < nl; l++)
                    dst[l] += g * src[l];
            }
            for (size_t l = 0; l < nl; l++)
                e += creal(dst[l]) * creal(dst[l]) + cimag(dst[l]) * cimag(dst[l]);
        }
        /* The energy of the harmonic in the original FRFs: sum_k g^2 = 1/w. */
        ch->energy_ratio = e / w;
        if (ch->energy_ratio > e_max)
            e_max = ch->energy_ratio;
    }
    for (size_t c = 0; c < N; c++)
        s->channels[c].energy_ratio = e_max > 0 ? s->channels[c].energy_ratio / e_max : 0;
    *out = s;
    s = NULL;
done:
    ema_wavenumber_split_free(s);
    free(rn), free(rd), free(sn), free(sd), free(ang);
    return st;
}

/* A selected pole and the channel it came from. */
typedef struct {
    double complex lambda;
    double f;              /* sort key: |unwindowed lambda| */
    size_t channel;
    size_t index;          /* position in the channel's LSFD result */
    double amplitude;      /* norm of its residues over the ring (all FRFs) */
    int leak;              /* taken for leakage of a stronger mode of another harmonic */
    double sf_hz, sz;      /* uncertainty of frequency and damping from the channel's fit */
    double consistency;    /* agreement of the channel's FRFs on the pole */
} wpole;

static int cmp_wpole(const void *a, const void *b)
{
    const wpole *x = a, *y = b;
    return (x->f > y->f) - (x->f < y->f);
}

/* Append the poles of src, found in channel ch, to the diagram dst (created on the first
 * call). */
static ema_status diagram_append(ema_stab_diagram **dst, const ema_stab_diagram *src,
                                 const ema_wavenumber_channel *ch, ema_error *err)
{
    ema_stab_diagram *d = *dst;
    if (!d) {
        d = ema_calloc(1, sizeof *d);
        if (!d)
            return ema_fail(err, EMA_ENOMEM, "diagram: out of memory");
        memcpy(d->method, src->method, sizeof d->method);
        memcpy(d->band_hz, src->band_hz, sizeof d->band_hz);
        d->order_min = src->order_min;
        d->order_max = src->order_max;
        d->order_step = src->order_step;
        d->n_orders = src->n_orders;
        *dst = d;
    }
    ema_pole *p = realloc(d->poles, (d->n_poles + src->n_poles + 1) * sizeof *p);
    if (!p)
        return ema_fail(err, EMA_ENOMEM, "diagram: out of memory");
    memcpy(p + d->n_poles, src->poles, src->n_poles * sizeof *p);
    for (size_t i = 0; i < src->n_poles; i++)
        p[d->n_poles + i].harmonic = ch->sine ? -(ch->n + 1) : ch->n + 1;
    d->poles = p;
    d->n_poles += src->n_poles;
    if (src->order_max > d->order_max)
        d->order_max = src->order_max;
    if (src->n_orders > d->n_orders)
        d->n_orders = src->n_orders;
    return EMA_OK;
}

static int cmp_pole_order(const void *a, const void *b)
{
    const ema_pole *x = a, *y = b;
    if (x->order != y->order)
        return (x->order > y->order) - (x->order < y->order);
    return (x->frequency_hz > y->frequency_hz) - (x->frequency_hz < y->frequency_hz);
}

/* The mode of channel wavenumber c nearest to f within hb (other than mode skip), or SIZE_MAX. */
static size_t mode_near(const ema_wavenumber_split *s, const wpole *wp, const ema_mode_set *ms,
                        int c, double f, double hb, size_t skip)
{
    size_t best = SIZE_MAX;
    for (size_t j = 0; j < ms->n_modes; j++) {
        double d = fabs(ms->modes[j].frequency_hz - f);
        if (j == skip || s->channels[wp[j].channel].n != c || d > hb)
            continue;
        if (best == SIZE_MAX || d < fabs(ms->modes[best].frequency_hz - f))
            best = j;
    }
    return best;
}

/* Uncertainty and contamination of each mode (wp[k] is mode k). The channel of wavenumber c
 * of an N-point ring also holds the wavenumbers N - c, N + c, 2 N - c, ... (spatial aliasing):
 * they continue the families beyond the fold at N/2. A family whose frequency flattens out with
 * the wavenumber (modes crowding below a local resonance) is flat at the fold when its modes in
 * the two highest harmonics that hold modes (h1 > h2; N/2 and N/2 - 1 when found) lie within
 * each other's half-power half-bandwidth; its aliases then lie close beyond the fold. A mode is
 * exposed when a mode of h1 and a mode of h2 (itself, when it is one of them) both lie within
 * its half-power half-bandwidth zeta f: its harmonic holds aliases beyond the fold (from h2's
 * mode towards h1's) that the fit cannot tell from it. Their distance D is bounded by the
 * farthest mode found beyond the fold within zeta f (in any harmonic: the crowd of folded modes
 * shows up as poles of its own), or is zeta f when there is none; an alias of at most the
 * mode's weight pulls the pole by up to D/2, so the pull is taken uniform in 0..D/2:
 * sigma = D / (2 sqrt 3) in frequency and D / (2 sqrt 3 f) in damping ratio, added in
 * quadrature to the fit's own uncertainty. */
static void alias_uncertainty(const ema_wavenumber_split *s, const wpole *wp, ema_mode_set *ms)
{
    int h1 = -1, h2 = -1;
    for (size_t k = 0; k < ms->n_modes; k++)
        h1 = s->channels[wp[k].channel].n > h1 ? s->channels[wp[k].channel].n : h1;
    for (size_t k = 0; k < ms->n_modes; k++) {
        int c = s->channels[wp[k].channel].n;
        if (c < h1 && c > h2)
            h2 = c;
    }
    for (size_t k = 0; k < ms->n_modes; k++) {
        ema_mode *m = &ms->modes[k];
        const double f = m->frequency_hz, hb = m->damping_ratio * f;
        const int ck = s->channels[wp[k].channel].n;
        size_t a = ck == h1 ? k : mode_near(s, wp, ms, h1, f, hb, k);
        size_t b = ck == h2 ? k : mode_near(s, wp, ms, h2, f, hb, k);
        double sf = wp[k].sf_hz, sz = wp[k].sz;
        m->contaminated = h2 >= 0 && a != SIZE_MAX && b != SIZE_MAX;
        if (m->contaminated) {
            double fa = ms->modes[a].frequency_hz, fb = ms->modes[b].frequency_hz;
            double side = fa >= fb ? 1 : -1, beyond = fmax(0, side * (fa - f)), dist = 0;
            for (size_t j = 0; j < ms->n_modes; j++) {
                double d = side * (ms->modes[j].frequency_hz - f);
                if (j != k && d > beyond && d > dist && d <= hb)
                    dist = d;
            }
            if (!(dist > 0))
                dist = hb;
            double sa = dist / (2 * sqrt(3.0)), za = sa / f;
            sf = isfinite(sf) ? sqrt(sf * sf + sa * sa) : sa;
            sz = isfinite(sz) ? sqrt(sz * sz + za * za) : za;
        }
        m->frequency_uncertainty_hz = isfinite(sf) ? sf : NAN;
        m->damping_uncertainty = isfinite(sz) ? sz : NAN;
    }
}

ema_status ema_wavenumber_modes(const ema_frf_set *set, const ema_modal_config *cfg,
                                const ema_select_config *sel, const ema_wavenumber_config *wcfg,
                                ema_mode_set **modes, ema_stab_diagram **diagram,
                                ema_lsfd_result **fit_out, ema_error *err)
{
    *modes = NULL;
    if (diagram)
        *diagram = NULL;
    if (fit_out)
        *fit_out = NULL;
    ema_modal_config mc = cfg ? *cfg : ema_modal_config_default();
    ema_wavenumber_config wc = wcfg ? *wcfg : ema_wavenumber_config_default();
    if (!(wc.min_energy_ratio >= 0 && wc.min_energy_ratio <= 1))
        return ema_fail(err, EMA_EINVAL, "min_energy_ratio = %g: expected 0..1",
                        wc.min_energy_ratio);
    if (!(wc.leak_ratio >= 0 && wc.leak_ratio < 1))
        return ema_fail(err, EMA_EINVAL, "leak_ratio = %g: expected 0 <= leak_ratio < 1",
                        wc.leak_ratio);
    ema_wavenumber_split *s = NULL;
    ema_status st = ema_wavenumber_split_create(set, &s, err);
    if (st)
        return st;
    const size_t nc = s->n_channels, nfix = s->n_fixed, N = s->n_ring;
    ema_lsfd_result **cfit = ema_calloc(nc, sizeof *cfit);
    ema_stab_diagram *all = NULL, *d = NULL;
    ema_lsfd_result *fit = NULL;
    wpole *wp = NULL;
    size_t n_wp = 0;
    double complex *lam = NULL;
    if (!cfit) {
        st = ema_fail(err, EMA_ENOMEM, "wavenumber modes: out of memory");
        goto done;
    }
    for (size_t c = 0; c < nc; c++) {
        ema_wavenumber_channel *ch = &s->channels[c];
        if (ch->energy_ratio < wc.min_energy_ratio || ch->energy_ratio == 0)
            continue;
        st = (wc.plscf ? ema_plscf_poles : ema_lsce_poles)(ch->frf, &mc, &d, err);
        if (st == EMA_ENODATA) {
            st = EMA_OK;
            continue;
        }
        if (st) {
            ema_error_prefix(err, "wavenumber %d (%s)", ch->n, ch->sine ? "sin" : "cos");
            goto done;
        }
        size_t n = 0;
        st = ema_stab_select(d, sel, &lam, &n, err);
        if (st == EMA_ENODATA) {
            st = EMA_OK;
            ema_stab_diagram_free(d);
            d = NULL;
            continue;
        }
        if (st || (diagram && (st = diagram_append(&all, d, ch, err))))
            goto done;
        /* the fit, the poles' uncertainty, and one pole for a mode found twice (also when the
         * uncertainty is not wanted in the modes) */
        ema_pole_uncertainty_result *u = NULL;
        size_t merged = 0;
        st = ema_identify_fit_poles(ch->frf, mc.band_hz, lam, &n, wc.residuals, d, &cfit[c], &u,
                                    &merged, err);
        if (st) {
            ema_error_prefix(err, "wavenumber %d (%s)", ch->n, ch->sine ? "sin" : "cos");
            goto done;
        }
        wpole *g = realloc(wp, (n_wp + n) * sizeof *g);
        if (!g) {
            free(u);
            st = ema_fail(err, EMA_ENOMEM, "wavenumber modes: out of memory");
            goto done;
        }
        wp = g;
        ema_stab_diagram_free(d);
        d = NULL;
        for (size_t r = 0; r < n; r++) {
            wp[n_wp].lambda = lam[r];
            wp[n_wp].f = cabs(ema_modal_unwindow(lam[r], set->exp_window_tau_s));
            wp[n_wp].channel = c;
            wp[n_wp].index = r;
            wp[n_wp].leak = 0;
            wp[n_wp].sf_hz = u[r].frequency_hz;
            wp[n_wp].sz = u[r].damping;
            wp[n_wp].consistency = u[r].consistency;
            n_wp++;
        }
        free(u);
        free(lam);
        lam = NULL;
    }
    if (n_wp == 0) {
        st = ema_fail(err, EMA_ENODATA, "no mode in any of the %zu wavenumber channels", nc);
        goto done;
    }
    /* Amplitude over the ring of each mode: its residues at the fixed DOFs times the norm of
     * the channel's pattern, sum_k g^2 = 1/w_c. */
    for (size_t r = 0; r < n_wp; r++) {
        const ema_wavenumber_channel *ch = &s->channels[wp[r].channel];
        const ema_lsfd_result *cf = cfit[wp[r].channel];
        int edge = ch->n == 0 || (N % 2 == 0 && (size_t)ch->n * 2 == N);
        double a = 0;
        for (size_t f = 0; f < nfix; f++) {
            double complex rho = cf->residue[f + wp[r].index * nfix];
            a += creal(rho * conj(rho));
        }
        wp[r].amplitude = sqrt(a * (edge ? (double)N : (double)N / 2));
    }
    /* Leakage: a mode far weaker than a mode of another harmonic at the same pole. */
    if (wc.leak_ratio > 0) {
        for (size_t r = 0; r < n_wp; r++) {
            double complex lr = ema_modal_unwindow(wp[r].lambda, set->exp_window_tau_s);
            wp[r].leak = 0;
            for (size_t q = 0; q < n_wp && !wp[r].leak; q++) {
                if (wp[q].channel == wp[r].channel ||
                    !(wp[r].amplitude < wc.leak_ratio * wp[q].amplitude))
                    continue;
                double complex lq = ema_modal_unwindow(wp[q].lambda, set->exp_window_tau_s);
                double zr = -creal(lr) / cabs(lr), zq = -creal(lq) / cabs(lq);
                wp[r].leak = fabs(cabs(lr) / cabs(lq) - 1) <= 0.005 && fabs(zr - zq) <= 0.2 * zq;
            }
        }
        size_t kept = 0;
        for (size_t r = 0; r < n_wp; r++)
            if (!wp[r].leak)
                wp[kept++] = wp[r];
        n_wp = kept;
    }
    qsort(wp, n_wp, sizeof *wp, cmp_wpole);
    /* Assemble the LSFD result over the set's FRFs. */
    const size_t nf = set->n_frf;
    fit = ema_calloc(1, sizeof *fit);
    if (!fit || !(fit->lambda = ema_calloc(n_wp, sizeof *fit->lambda)) ||
        !(fit->residue = ema_calloc(nf * n_wp, sizeof *fit->residue)) ||
        !(fit->lower = ema_calloc(nf, sizeof *fit->lower)) ||
        !(fit->upper = ema_calloc(nf, sizeof *fit->upper))) {
        st = ema_fail(err, EMA_ENOMEM, "wavenumber modes: out of memory");
        goto done;
    }
    fit->n_modes = n_wp;
    fit->n_frf = nf;
    for (size_t c = 0; c < nc; c++)
        if (cfit[c]) {
            memcpy(fit->band_hz, cfit[c]->band_hz, sizeof fit->band_hz);
            break;
        }
    for (size_t r = 0; r < n_wp; r++) {
        const ema_wavenumber_channel *ch = &s->channels[wp[r].channel];
        const ema_lsfd_result *cf = cfit[wp[r].channel];
        fit->lambda[r] = wp[r].lambda;
        for (size_t k = 0; k < N; k++) {
            double g = ema_wavenumber_pattern(ch, s->ring_angle_rad[k]);
            for (size_t f = 0; f < nfix; f++)
                fit->residue[s->frf_index[f + k * nfix] + r * nf] =
                    g * cf->residue[f + wp[r].index * nfix];
        }
    }
    /* Residuals: the inverse transform over the channels that were fitted. */
    for (size_t c = 0; c < nc; c++) {
        if (!cfit[c])
            continue;
        for (size_t k = 0; k < N; k++) {
            double g = ema_wavenumber_pattern(&s->channels[c], s->ring_angle_rad[k]);
            for (size_t f = 0; f < nfix; f++) {
                size_t i = s->frf_index[f + k * nfix];
                fit->lower[i] += g * cfit[c]->lower[f];
                fit->upper[i] += g * cfit[c]->upper[f];
            }
        }
    }
    if ((st = ema_modal_modes(set, fit, wc.plscf ? "plscf" : "lsce", modes, err)))
        goto done;
    /* ema_modal_modes orders by the same key: the channel of mode k is that of wp[k]. */
    for (size_t k = 0; k < (*modes)->n_modes; k++)
        (*modes)->modes[k].n = s->channels[wp[k].channel].n;
    ema_strlcpy((*modes)->route, "wavenumber", sizeof (*modes)->route);
    (*modes)->ring_points = (int)N;
    if (wc.uncertainty)
        alias_uncertainty(s, wp, *modes);
    if (diagram && all) {
        qsort(all->poles, all->n_poles, sizeof *all->poles, cmp_pole_order);
        *diagram = all;
        all = NULL;
    }
    if (fit_out) {
        *fit_out = fit;
        fit = NULL;
    }
done:
    if (st && *modes) {
        ema_mode_set_free(*modes);
        *modes = NULL;
    }
    for (size_t c = 0; cfit && c < nc; c++)
        ema_lsfd_result_free(cfit[c]);
    free(cfit);
    free(lam);
    free(wp);
    ema_lsfd_result_free(fit);
    ema_stab_diagram_free(d);
    ema_stab_diagram_free(all);
    ema_wavenumber_split_free(s);
    return st;
}
