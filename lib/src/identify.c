/* The identification chain of `ema modes` and `ema report`: screening, route, estimation,
 * uncertainty (docs/modal.md, "The identification chain"). */
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ema/identify.h"
#include "ema/wavenumber.h"
#include "identify_private.h"
#include "internal.h"
#include "modal_private.h"

ema_identify_config ema_identify_config_default(void)
{
    ema_identify_config c;
    memset(&c, 0, sizeof c);
    c.modal = ema_modal_config_default();
    c.route = EMA_ROUTE_AUTO;
    c.screen = 1;
    c.screen_cfg = ema_screen_config_default();
    c.residuals = 1;
    c.uncertainty = 1;
    return c;
}

void ema_identify_result_free(ema_identify_result *r)
{
    if (!r)
        return;
    ema_mode_set_free(r->modes);
    ema_stab_diagram_free(r->diagram);
    ema_frf_set_free(r->used);
    ema_lsfd_result_free(r->fit);
    free(r->screen);
    free(r->excluded);
    memset(r, 0, sizeof *r);
}

/* Whether DOF (node, dir) is on either side of an FRF of s. */
static int dof_in_set(const ema_frf_set *s, int node, int dir)
{
    for (size_t i = 0; i < s->n_frf; i++)
        if ((s->resp_node[i] == node && s->resp_dir[i] == dir) ||
            (s->ref_node[i] == node && s->ref_dir[i] == dir))
            return 1;
    return 0;
}

static int dof_in_list(const int *node, const int *dir, size_t n, int nd, int dd)
{
    for (size_t j = 0; j < n; j++)
        if (node[j] == nd && dir[j] == dd)
            return 1;
    return 0;
}

/* The mode set over the DOFs of ms plus every DOF of the input set that no used FRF measures
 * (zero entries, listed as excluded DOFs), with the excluded FRFs recorded. */
static ema_status complete_set(const ema_frf_set *set, const ema_identify_result *res,
                               ema_mode_set **ms_io, ema_error *err)
{
    ema_mode_set *ms = *ms_io;
    const size_t nf = set->n_frf;
    int *xn = ema_calloc(2 * nf, sizeof *xn), *xd = ema_calloc(2 * nf, sizeof *xd);
    if (!xn || !xd) {
        free(xn), free(xd);
        return ema_fail(err, EMA_ENOMEM, "mode set: out of memory");
    }
    size_t nx = 0;
    for (size_t i = 0; i < nf; i++)
        for (int side = 0; side < 2; side++) {
            int nd = side ? set->ref_node[i] : set->resp_node[i];
            int dd = side ? set->ref_dir[i] : set->resp_dir[i];
            if (!dof_in_set(res->used, nd, dd) && !dof_in_list(xn, xd, nx, nd, dd) &&
                !dof_in_list(ms->dof_node, ms->dof_dir, ms->n_dof, nd, dd))
                xn[nx] = nd, xd[nx] = dd, nx++;
        }
    ema_mode_set *out = NULL;
    ema_status st = ema_mode_set_alloc(&out, ms->n_modes, ms->n_dof + nx, err);
    if (st) {
        free(xn), free(xd);
        return st;
    }
    memcpy(out->method, ms->method, sizeof out->method);
    memcpy(out->frf_type, ms->frf_type, sizeof out->frf_type);
    memcpy(out->scaling, ms->scaling, sizeof out->scaling);
    memcpy(out->band_hz, ms->band_hz, sizeof out->band_hz);
    memcpy(out->dof_node, ms->dof_node, ms->n_dof * sizeof *out->dof_node);
    memcpy(out->dof_dir, ms->dof_dir, ms->n_dof * sizeof *out->dof_dir);
    memcpy(out->dof_node + ms->n_dof, xn, nx * sizeof *xn);
    memcpy(out->dof_dir + ms->n_dof, xd, nx * sizeof *xd);
    for (size_t k = 0; k < ms->n_modes; k++) {
        double complex *sh = out->modes[k].shape;
        out->modes[k] = ms->modes[k];
        out->modes[k].shape = sh;
        memcpy(sh, ms->modes[k].shape, ms->n_dof * sizeof *sh);
    }
    if ((st = ema_mode_set_copy_provenance(out, ms, err)) ||
        (set->n_points && (st = ema_mode_set_set_points(out, set->points, set->n_points, err))))
        goto fail;
    size_t ne = 0;
    for (size_t i = 0; i < nf; i++)
        ne += res->excluded[i] != 0;
    if (ne && !(out->excluded_frfs = ema_calloc(ne, sizeof *out->excluded_frfs))) {
        st = ema_fail(err, EMA_ENOMEM, "mode set: out of memory");
        goto fail;
    }
    for (size_t i = 0; i < nf; i++) {
        if (!res->excluded[i])
            continue;
        ema_excluded_frf *x = &out->excluded_frfs[out->n_excluded_frfs++];
        x->resp_node = set->resp_node[i];
        x->resp_dir = set->resp_dir[i];
        x->ref_node = set->ref_node[i];
        x->ref_dir = set->ref_dir[i];
        const ema_screen_entry *e = res->screen ? &res->screen[i] : NULL;
        ema_strlcpy(x->reason, e ? ema_frf_verdict_name(e->verdict) : "excluded",
                    sizeof x->reason);
        x->roughness = e && isfinite(e->roughness) ? e->roughness : NAN;
        x->median_coherence = e ? e->median_coherence : NAN;
        if (e && e->verdict == EMA_FRF_LIVE)
            ema_strlcpy(x->reason, "row", sizeof x->reason);
    }
    if (nx) {
        out->excluded_dof_node = ema_calloc(nx, sizeof(int));
        out->excluded_dof_dir = ema_calloc(nx, sizeof(int));
        if (!out->excluded_dof_node || !out->excluded_dof_dir) {
            st = ema_fail(err, EMA_ENOMEM, "mode set: out of memory");
            goto fail;
        }
        memcpy(out->excluded_dof_node, xn, nx * sizeof *xn);
        memcpy(out->excluded_dof_dir, xd, nx * sizeof *xd);
        out->n_excluded_dofs = nx;
    }
    free(xn), free(xd);
    ema_mode_set_free(ms);
    *ms_io = out;
    return EMA_OK;
fail:
    free(xn), free(xd);
    ema_mode_set_free(out);
    return st;
}

/* The per-wavenumber route needs every ring point of a fixed DOF: a DOF on the fixed side of
 * the grid is left out with all its FRFs when at least half of them are dead, and kept with
 * all of them otherwise. */
static void exclude_rows(const ema_frf_set *set, const ema_wavenumber_split *sp,
                         unsigned char *excl)
{
    const size_t nf = set->n_frf;
    for (size_t f = 0; f < sp->n_fixed; f++) {
        size_t dead = 0;
        for (size_t k = 0; k < sp->n_ring; k++)
            dead += excl[sp->frf_index[f + k * sp->n_fixed]] != 0;
        unsigned char v = 2 * dead >= sp->n_ring;
        for (size_t k = 0; k < sp->n_ring; k++)
            excl[sp->frf_index[f + k * sp->n_fixed]] = v;
    }
    (void)nf;
}

/* Index of the fit pole of each mode: ema_modal_modes orders the poles by |unwindowed pole|. */
static void mode_to_pole(const ema_lsfd_result *fit, double tau_s, size_t *idx)
{
    const size_t n = fit->n_modes;
    for (size_t r = 0; r < n; r++)
        idx[r] = r;
    for (size_t i = 1; i < n; i++)
        for (size_t j = i; j > 0; j--) {
            double a = cabs(ema_modal_unwindow(fit->lambda[idx[j - 1]], tau_s));
            double b = cabs(ema_modal_unwindow(fit->lambda[idx[j]], tau_s));
            if (!(b < a))
                break;
            size_t t = idx[j];
            idx[j] = idx[j - 1];
            idx[j - 1] = t;
        }
}

/* A point in time: wall clock and CPU time of the process, seconds. */
typedef struct stamp {
    double wall_s, cpu_s;
} stamp;

static stamp stamp_now(void)
{
    struct timespec w, c;
    clock_gettime(CLOCK_MONOTONIC, &w);
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c);
    stamp s = {(double)w.tv_sec + 1e-9 * (double)w.tv_nsec,
               (double)c.tv_sec + 1e-9 * (double)c.tv_nsec};
    return s;
}

static ema_stage_time stage_between(stamp a, stamp b)
{
    ema_stage_time t = {b.wall_s - a.wall_s, b.cpu_s - a.cpu_s};
    return t;
}

static ema_stage_time stage_of(double wall_s, double cpu_s)
{
    ema_stage_time t = {wall_s, cpu_s};
    return t;
}

/* The whole-set route. *selected: the time when the poles had been selected (the rest of the
 * route is LSFD, uncertainty and the mode set). */
static ema_status whole_set(const ema_identify_config *c, ema_identify_result *res,
                            stamp *selected, ema_error *err)
{
    const ema_frf_set *set = res->used;
    ema_modal_config mc = c->modal;
    int plscf = c->method == 2;
    if (plscf && !c->order_max_given) {
        mc.order_max = ema_plscf_default_order_max(set, &mc);
        if (mc.order_max < mc.order_min)
            mc.order_max = mc.order_min;
    }
    ema_identify_timing *tm = &res->timing;
    ema_lsce_timing lt;
    memset(&lt, 0, sizeof lt);
    stamp t0 = stamp_now();
    ema_status st = plscf ? ema_plscf_poles(set, &mc, &res->diagram, err)
                          : ema_lsce_poles_timed(set, &mc, &res->diagram, &lt, err);
    if (st)
        return st;
    stamp t1 = stamp_now();
    if (plscf) {
        tm->poles = stage_between(t0, t1);
        tm->stabilization = stage_of(0, 0);
    } else {
        tm->impulse = stage_of(lt.ir_s + lt.virtual_s, lt.ir_cpu_s + lt.virtual_cpu_s);
        tm->least_squares = stage_of(lt.qr_s, lt.qr_cpu_s);
        tm->poles = stage_of(lt.poles_s, lt.poles_cpu_s);
        tm->mode_vectors = stage_of(lt.vectors_s, lt.vectors_cpu_s);
        tm->stabilization = stage_of(lt.classify_s, lt.classify_cpu_s);
    }
    double complex *lam = NULL;
    size_t n = 0;
    if (c->select_hz && c->n_select) {
        if (!(lam = ema_calloc(c->n_select, sizeof *lam)))
            return ema_fail(err, EMA_ENOMEM, "out of memory");
        if ((st = ema_stab_pick(res->diagram, c->select_hz, c->n_select, lam, err))) {
            free(lam);
            return st;
        }
        n = c->n_select;
    } else if ((st = ema_stab_select(res->diagram, NULL, &lam, &n, err))) {
        return st;
    }
    *selected = stamp_now();
    tm->stabilization.wall_s += selected->wall_s - t1.wall_s;
    tm->stabilization.cpu_s += selected->cpu_s - t1.cpu_s;
    ema_pole_uncertainty_result *u = NULL;
    size_t merged = 0;
    if (!(c->select_hz && c->n_select)) /* a mode found twice becomes one pole */
        st = ema_identify_fit_poles(set, mc.band_hz, lam, &n, c->residuals, res->diagram,
                                    &res->fit, &u, &merged, err);
    else
        st = ema_lsfd_fit(set, mc.band_hz, lam, n, c->residuals, &res->fit, err);
    free(lam);
    if (st || (st = ema_modal_modes(set, res->fit, plscf ? "plscf" : "lsce", &res->modes, err))) {
        free(u);
        return st;
    }
    ema_strlcpy(res->modes->route, "whole-set", sizeof res->modes->route);
    if (!c->uncertainty) {
        free(u);
        return EMA_OK;
    }
    if (!u) { /* a manual selection: the poles as picked, none merged */
        if (!(u = ema_calloc(n, sizeof *u)))
            return ema_fail(err, EMA_ENOMEM, "out of memory");
        if ((st = ema_pole_uncertainty(set, res->fit, res->diagram, c->residuals, u, err))) {
            free(u);
            return st;
        }
    }
    size_t *idx = ema_calloc(n ? n : 1, sizeof *idx);
    if (!idx) {
        free(u);
        return ema_fail(err, EMA_ENOMEM, "out of memory");
    }
    mode_to_pole(res->fit, set->exp_window_tau_s, idx);
    for (size_t k = 0; k < res->modes->n_modes && k < n; k++) {
        const ema_pole_uncertainty_result *e = &u[idx[k]];
        ema_mode *m = &res->modes->modes[k];
        m->frequency_uncertainty_hz = isfinite(e->frequency_hz) ? e->frequency_hz : NAN;
        m->damping_uncertainty = isfinite(e->damping) ? e->damping : NAN;
    }
    free(u), free(idx);
    return st;
}

ema_status ema_identify(const ema_frf_set *set, const ema_identify_config *cfg,
                        ema_identify_result *res, ema_error *err)
{
    memset(res, 0, sizeof *res);
    const stamp t_start = stamp_now();
    {
        ema_identify_timing *tm = &res->timing;
        ema_stage_time *all[] = {&tm->screening, &tm->impulse, &tm->least_squares, &tm->poles,
                                 &tm->mode_vectors, &tm->stabilization, &tm->lsfd,
                                 &tm->per_wavenumber, &tm->total};
        for (size_t k = 0; k < sizeof all / sizeof all[0]; k++)
            *all[k] = stage_of(NAN, NAN);
    }
    ema_identify_config c = cfg ? *cfg : ema_identify_config_default();
    if (c.method < 0 || c.method > 2 || c.route < EMA_ROUTE_AUTO ||
        c.route > EMA_ROUTE_WHOLE_SET)
        return ema_fail(err, EMA_EINVAL, "method %d, route %d: expected 0..2 and 0..2", c.method,
                        c.route);
    if (c.route == EMA_ROUTE_WAVENUMBER && c.select_hz && c.n_select)
        return ema_fail(err, EMA_EINVAL, "a manual selection works on the whole set, not per "
                        "wavenumber");
    ema_status st = ema_modal_config_check(&c.modal, err);
    if (st)
        return st;
    const size_t nf = set->n_frf;
    res->n_frf = nf;
    res->excluded = ema_calloc(nf, 1);
    if (!res->excluded)
        return ema_fail(err, EMA_ENOMEM, "out of memory");
    if (c.screen) {
        if (!(res->screen = ema_calloc(nf, sizeof *res->screen))) {
            st = ema_fail(err, EMA_ENOMEM, "out of memory");
            goto fail;
        }
        if ((st = ema_screen_frfs(set, c.modal.band_hz, &c.screen_cfg, res->screen, err)))
            goto fail;
        for (size_t i = 0; i < nf; i++)
            res->excluded[i] = res->screen[i].verdict != EMA_FRF_LIVE;
    }
    /* The route: per wavenumber when the set splits over a ring. */
    int wavenumber = 0;
    ema_wavenumber_split *sp = NULL;
    if (c.route == EMA_ROUTE_WAVENUMBER ||
        (c.route == EMA_ROUTE_AUTO && !(c.select_hz && c.n_select))) {
        ema_error e2;
        ema_error_clear(&e2);
        st = ema_wavenumber_split_create(set, &sp, &e2);
        if (st == EMA_OK) {
            wavenumber = 1;
            exclude_rows(set, sp, res->excluded);
            ema_wavenumber_split_free(sp);
        } else if (st == EMA_ENOMEM || c.route == EMA_ROUTE_WAVENUMBER) {
            *err = e2;
            goto fail;
        } else {
            snprintf(res->note, sizeof res->note, "not per wavenumber: %s",
                     ema_error_detail(&e2));
            st = EMA_OK;
        }
    }
    unsigned char *keep = ema_calloc(nf, 1);
    if (!keep) {
        st = ema_fail(err, EMA_ENOMEM, "out of memory");
        goto fail;
    }
    size_t n_keep = 0;
    for (size_t i = 0; i < nf; i++)
        n_keep += keep[i] = !res->excluded[i];
    if (n_keep == 0) {
        free(keep);
        st = ema_fail(err, EMA_EINVAL, "every one of the %zu FRFs is zero, constant or at the "
                      "noise floor: nothing to identify", nf);
        goto fail;
    }
    st = ema_frf_set_subset(set, keep, &res->used, err);
    free(keep);
    if (st)
        goto fail;
    const stamp t_route = stamp_now();
    res->timing.screening = stage_between(t_start, t_route);
    stamp t_selected = t_route;
    if (wavenumber) {
        ema_wavenumber_config wc = ema_wavenumber_config_default();
        wc.plscf = c.method != 1;
        wc.residuals = c.residuals;
        wc.uncertainty = c.uncertainty;
        st = ema_wavenumber_modes(res->used, &c.modal, NULL, &wc, &res->modes, &res->diagram,
                                  &res->fit, err);
    } else {
        st = whole_set(&c, res, &t_selected, err);
    }
    if (st || (st = complete_set(set, res, &res->modes, err)))
        goto fail;
    const stamp t_end = stamp_now();
    if (wavenumber)
        res->timing.per_wavenumber = stage_between(t_route, t_end);
    else
        res->timing.lsfd = stage_between(t_selected, t_end);
    res->timing.total = stage_between(t_start, t_end);
    return EMA_OK;
fail:
    ema_identify_result_free(res);
    return st;
}
