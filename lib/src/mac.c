/* MAC, doublet subspace MAC, DOF matching between mode sets, Hungarian pairing and COMAC.
 * See docs/mac.md. */
#include <complex.h>
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "ema/io.h"
#include "ema/mac.h"
#include "internal.h"

static double norm2(const double complex *a, size_t n)
{
    double s = 0;
    for (size_t i = 0; i < n; i++)
        s += creal(a[i]) * creal(a[i]) + cimag(a[i]) * cimag(a[i]);
    return s;
}

/* a^H b */
static double complex dot(const double complex *a, const double complex *b, size_t n)
{
    double complex s = 0;
    for (size_t i = 0; i < n; i++)
        s += conj(a[i]) * b[i];
    return s;
}

static double clamp01(double x)
{
    return x < 0 ? 0 : x > 1 ? 1 : x;
}

double ema_mac_value(const double complex *a, const double complex *b, size_t n)
{
    double aa = norm2(a, n), bb = norm2(b, n);
    if (!(aa > 0) || !(bb > 0))
        return NAN;
    double complex ab = dot(a, b, n);
    double num = creal(ab) * creal(ab) + cimag(ab) * cimag(ab);
    return clamp01(num / (aa * bb));
}

double ema_mac_subspace(const double complex *a, const double complex *b1,
                        const double complex *b2, size_t n, double complex *proj)
{
    double aa = norm2(a, n), n1 = norm2(b1, n), n2 = norm2(b2, n);
    if (!(aa > 0) || (!(n1 > 0) && !(n2 > 0)))
        return NAN;
    /* Orthonormal basis q1, q2 of span{b1, b2} by Gram-Schmidt (twice, for accuracy). */
    const double complex *first = n1 >= n2 ? b1 : b2, *second = n1 >= n2 ? b2 : b1;
    double s1 = 1.0 / sqrt(n1 >= n2 ? n1 : n2), ns = n1 >= n2 ? n2 : n1;
    double complex *q = ema_calloc(2 * n, sizeof *q);
    if (!q)
        return NAN;
    double complex *q1 = q, *q2 = q + n;
    for (size_t i = 0; i < n; i++)
        q1[i] = first[i] * s1;
    int two = 0;
    if (ns > 0) {
        for (size_t i = 0; i < n; i++)
            q2[i] = second[i];
        for (int pass = 0; pass < 2; pass++) {
            double complex c = dot(q1, q2, n);
            for (size_t i = 0; i < n; i++)
                q2[i] -= c * q1[i];
        }
        double r = norm2(q2, n);
        if (r > 1e-20 * ns) {
            double s = 1.0 / sqrt(r);
            for (size_t i = 0; i < n; i++)
                q2[i] *= s;
            two = 1;
        }
    }
    double complex c1 = dot(q1, a, n), c2 = two ? dot(q2, a, n) : 0;
    double num = creal(c1) * creal(c1) + cimag(c1) * cimag(c1) + creal(c2) * creal(c2) +
                 cimag(c2) * cimag(c2);
    if (proj)
        for (size_t i = 0; i < n; i++)
            proj[i] = c1 * q1[i] + (two ? c2 * q2[i] : 0);
    free(q);
    return clamp01(num / aa);
}

void ema_mac_config_default(ema_mac_config *c)
{
    memset(c, 0, sizeof *c);
    c->match = EMA_MAC_MATCH_AUTO;
    c->angle_tol_deg = 5.0;
    c->parts = NULL;
    c->threshold = 0.8;
    c->doublets = 1;
    c->doublet_rel_tol = 0.002;
}

void ema_mac_result_free(ema_mac_result *r)
{
    if (!r)
        return;
    free(r->mac);
    free(r->doublet_a);
    free(r->doublet_b);
    free(r->dof_node_a);
    free(r->dof_node_b);
    free(r->dof_dir);
    free(r->pairs);
    free(r->comac);
    free(r);
}

/* ---- doublets ---- */

void ema_mac_doublets(const ema_mode_set *s, double rel_tol, int *partner)
{
    size_t n = s->n_modes;
    for (size_t k = 0; k < n; k++)
        partner[k] = -1;
    /* Known family and wavenumber: a doublet only while its two modes are not resolved apart,
     * their gap within rel_tol of the mean frequency or within their half-power bandwidth
     * (zeta_1 f_1 + zeta_2 f_2, the mean of the two 2 zeta f). A split pair resolved apart (a
     * non-uniform tire) has definite shapes: its modes are compared one by one. */
    for (size_t i = 0; i < n; i++) {
        const ema_mode *a = &s->modes[i];
        if (partner[i] >= 0 || !a->family[0] || a->n < 1)
            continue;
        for (size_t j = i + 1; j < n; j++) {
            const ema_mode *b = &s->modes[j];
            if (partner[j] >= 0 || b->n != a->n || strcmp(b->family, a->family) != 0)
                continue;
            double gap = fabs(a->frequency_hz - b->frequency_hz);
            double bw = a->damping_ratio * a->frequency_hz + b->damping_ratio * b->frequency_hz;
            double tol = rel_tol * 0.5 * (a->frequency_hz + b->frequency_hz);
            if (gap <= tol || gap <= bw) {
                partner[i] = (int)j;
                partner[j] = (int)i;
            }
            break; /* one family and n hold one doublet: the first other member decides */
        }
    }
    /* Unknown family or n: close frequencies, closest pairs first. */
    if (!(rel_tol > 0))
        return;
    for (;;) {
        double best = INFINITY;
        size_t bi = 0, bj = 0;
        for (size_t i = 0; i < n; i++) {
            const ema_mode *a = &s->modes[i];
            if (partner[i] >= 0 || (a->family[0] && a->n >= 0))
                continue;
            for (size_t j = i + 1; j < n; j++) {
                const ema_mode *b = &s->modes[j];
                if (partner[j] >= 0 || (b->family[0] && b->n >= 0))
                    continue;
                if (a->n >= 0 && b->n >= 0 && a->n != b->n)
                    continue; /* known wavenumbers that differ are never one doublet */
                double d = fabs(a->frequency_hz - b->frequency_hz) /
                           (0.5 * (a->frequency_hz + b->frequency_hz));
                if (d <= rel_tol && d < best) {
                    best = d;
                    bi = i;
                    bj = j;
                }
            }
        }
        if (!isfinite(best))
            break;
        partner[bi] = (int)bj;
        partner[bj] = (int)bi;
    }
}

/* ---- assignment ---- */

ema_status ema_mac_assign(const double *score, size_t n_rows, size_t n_cols, long *col_of_row,
                          ema_error *err)
{
    if (!score || !col_of_row || n_rows == 0 || n_cols == 0)
        return ema_fail(err, EMA_EINVAL, "assignment of an empty %zu x %zu matrix", n_rows,
                        n_cols);
    for (size_t i = 0; i < n_rows * n_cols; i++)
        if (!isfinite(score[i]))
            return ema_fail(err, EMA_EINVAL, "assignment: score %zu is not finite", i);
    /* Work on a matrix with no more rows than columns (transpose if needed); cost = -score.
     * Shortest augmenting paths with row and column potentials, 1-based with a virtual column 0. */
    int tr = n_rows > n_cols;
    size_t n = tr ? n_cols : n_rows, m = tr ? n_rows : n_cols;
    double *u = ema_calloc(n + 1, sizeof *u), *v = ema_calloc(m + 1, sizeof *v);
    double *minv = ema_calloc(m + 1, sizeof *minv);
    size_t *p = ema_calloc(m + 1, sizeof *p), *way = ema_calloc(m + 1, sizeof *way);
    unsigned char *used = ema_calloc(m + 1, 1);
    if (!u || !v || !minv || !p || !way || !used) {
        free(u), free(v), free(minv), free(p), free(way), free(used);
        return ema_fail(err, EMA_ENOMEM, "assignment: out of memory");
    }
#define COST(i, j) (-(tr ? score[(j) + (i) * n_rows] : score[(i) + (j) * n_rows]))
    for (size_t i = 1; i <= n; i++) {
        p[0] = i;
        size_t j0 = 0;
        for (size_t j = 0; j <= m; j++) {
            minv[j] = INFINITY;
            used[j] = 0;
        }
        do {
            used[j0] = 1;
            size_t i0 = p[j0], j1 = 0;
            double delta = INFINITY;
            for (size_t j = 1; j <= m; j++) {
                if (used[j])
                    continue;
                double cur = COST(i0 - 1, j - 1) - u[i0] - v[j];
                if (cur < minv[j]) {
                    minv[j] = cur;
                    way[j] = j0;
                }
                if (minv[j] < delta) {
                    delta = minv[j];
                    j1 = j;
                }
            }
            for (size_t j = 0; j <= m; j++) {
                if (used[j]) {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
        } while (p[j0] != 0);
        do {
            size_t j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
        } while (j0);
    }
#undef COST
    for (size_t i = 0; i < n_rows; i++)
        col_of_row[i] = -1;
    for (size_t j = 1; j <= m; j++)
        if (p[j]) {
            size_t r = p[j] - 1, c = j - 1;
            if (tr)
                col_of_row[c] = (long)r;
            else
                col_of_row[r] = (long)c;
        }
    free(u), free(v), free(minv), free(p), free(way), free(used);
    return EMA_OK;
}

/* ---- DOF matching ---- */

static int sgn(int d)
{
    return d < 0 ? -1 : 1;
}

static int axis_of(int d)
{
    return d < 0 ? -d : d;
}

/* Is part in the comma-separated list? */
static int part_selected(const char *list, const char *part)
{
    if (!list || !list[0])
        return 1;
    if (!part || !part[0])
        return 0;
    size_t len = strlen(part);
    const char *s = list;
    while (*s) {
        while (*s == ',' || isspace((unsigned char)*s))
            s++;
        const char *e = s;
        while (*e && *e != ',')
            e++;
        const char *t = e;
        while (t > s && isspace((unsigned char)t[-1]))
            t--;
        if ((size_t)(t - s) == len && strncasecmp(s, part, len) == 0)
            return 1;
        s = e;
    }
    return 0;
}

static int has_full_geometry(const ema_mode_set *s)
{
    for (size_t j = 0; j < s->n_dof; j++) {
        const ema_point *p = ema_mode_set_point(s, s->dof_node[j]);
        if (!p || !p->part[0] || !isfinite(p->angle_deg))
            return 0;
    }
    return 1;
}

static double angle_diff_deg(double a, double b)
{
    double d = fmod(a - b, 360.0);
    if (d > 180)
        d -= 360;
    if (d < -180)
        d += 360;
    return fabs(d);
}

typedef struct dof_map {
    size_t n;
    size_t *ja, *jb;  /* DOF positions in A and B */
    double *sign;     /* +1 or -1: direction senses differ */
} dof_map;

static void dof_map_free(dof_map *m)
{
    free(m->ja);
    free(m->jb);
    free(m->sign);
}

static ema_status match_dofs(const ema_mode_set *a, const ema_mode_set *b,
                             const ema_mac_config *cfg, ema_mac_match how, dof_map *m,
                             ema_error *err)
{
    m->n = 0;
    m->ja = ema_calloc(a->n_dof, sizeof *m->ja);
    m->jb = ema_calloc(a->n_dof, sizeof *m->jb);
    m->sign = ema_calloc(a->n_dof, sizeof *m->sign);
    if (!m->ja || !m->jb || !m->sign)
        return ema_fail(err, EMA_ENOMEM, "MAC: out of memory");
    for (size_t j = 0; j < a->n_dof; j++) {
        const ema_point *pa = ema_mode_set_point(a, a->dof_node[j]);
        if (cfg->parts && cfg->parts[0] && !part_selected(cfg->parts, pa ? pa->part : NULL))
            continue;
        int ax = axis_of(a->dof_dir[j]);
        long best = -1;
        if (how == EMA_MAC_MATCH_NODE) {
            for (size_t k = 0; k < b->n_dof; k++)
                if (b->dof_node[k] == a->dof_node[j] && axis_of(b->dof_dir[k]) == ax) {
                    best = (long)k;
                    break;
                }
        } else {
            double bd = INFINITY;
            for (size_t k = 0; k < b->n_dof; k++) {
                if (axis_of(b->dof_dir[k]) != ax)
                    continue;
                const ema_point *pb = ema_mode_set_point(b, b->dof_node[k]);
                if (!pa || !pb || strcasecmp(pa->part, pb->part) != 0)
                    continue;
                double d = angle_diff_deg(pa->angle_deg, pb->angle_deg);
                if (d <= cfg->angle_tol_deg && d < bd) {
                    bd = d;
                    best = (long)k;
                }
            }
        }
        if (best < 0)
            continue;
        m->ja[m->n] = j;
        m->jb[m->n] = (size_t)best;
        m->sign[m->n] = sgn(a->dof_dir[j]) * sgn(b->dof_dir[best]);
        m->n++;
    }
    if (m->n < 2) {
        char what[160];
        if (how == EMA_MAC_MATCH_NODE)
            snprintf(what, sizeof what, "by node number and direction");
        else
            snprintf(what, sizeof what, "by part, direction and angle within %g deg",
                     cfg->angle_tol_deg);
        return ema_fail(err, EMA_ENODATA, "%s DOF%s in common (matched %s%s%s): MAC needs at "
                        "least 2",
                        m->n ? "only 1" : "no", m->n == 1 ? "" : "s", what,
                        cfg->parts && cfg->parts[0] ? ", parts " : "",
                        cfg->parts && cfg->parts[0] ? cfg->parts : "");
    }
    return EMA_OK;
}

/* Shapes of a set restricted to the matched DOFs: n_modes x nd, mode k at v + k * nd. */
static double complex *gather(const ema_mode_set *s, const size_t *pos, const double *sign,
                              size_t nd)
{
    double complex *v = ema_calloc(s->n_modes * nd, sizeof *v);
    if (!v)
        return NULL;
    for (size_t k = 0; k < s->n_modes; k++)
        for (size_t d = 0; d < nd; d++)
            v[k * nd + d] = s->modes[k].shape[pos[d]] * (sign ? sign[d] : 1.0);
    return v;
}

static void normalise(double complex *x, size_t n)
{
    double s = norm2(x, n);
    if (s > 0) {
        s = 1.0 / sqrt(s);
        for (size_t i = 0; i < n; i++)
            x[i] *= s;
    }
}

/* COMAC per DOF over the pairs: both shapes of a pair at unit norm, the second rotated to the
 * phase of the first (doublets: the best combination of the doublet). */
static ema_status comac(ema_mac_result *r, const double complex *va, const double complex *vb,
                        size_t nd, ema_error *err)
{
    r->comac = ema_calloc(nd, sizeof *r->comac);
    double complex *x = ema_calloc(nd, sizeof *x), *y = ema_calloc(nd, sizeof *y);
    double complex *num = ema_calloc(nd, sizeof *num);
    double *sx = ema_calloc(nd, sizeof *sx), *sy = ema_calloc(nd, sizeof *sy);
    if (!r->comac || !x || !y || !num || !sx || !sy) {
        free(x), free(y), free(num), free(sx), free(sy);
        return ema_fail(err, EMA_ENOMEM, "COMAC: out of memory");
    }
    for (size_t p = 0; p < r->n_pairs; p++) {
        size_t i = r->pairs[p].a, j = r->pairs[p].b;
        memcpy(x, va + i * nd, nd * sizeof *x);
        memcpy(y, vb + j * nd, nd * sizeof *y);
        normalise(x, nd);
        normalise(y, nd);
        if (r->pairs[p].doublet && r->doublet_b[j] >= 0) {
            ema_mac_subspace(x, vb + j * nd, vb + (size_t)r->doublet_b[j] * nd, nd, y);
        } else if (r->pairs[p].doublet && r->doublet_a[i] >= 0) {
            ema_mac_subspace(y, va + i * nd, va + (size_t)r->doublet_a[i] * nd, nd, x);
        }
        normalise(x, nd);
        normalise(y, nd);
        double complex c = dot(y, x, nd);
        double ac = cabs(c);
        if (ac > 0)
            for (size_t d = 0; d < nd; d++)
                y[d] *= c / ac;
        for (size_t d = 0; d < nd; d++) {
            num[d] += x[d] * conj(y[d]);
            sx[d] += creal(x[d] * conj(x[d]));
            sy[d] += creal(y[d] * conj(y[d]));
        }
    }
    for (size_t d = 0; d < nd; d++) {
        double a2 = creal(num[d]) * creal(num[d]) + cimag(num[d]) * cimag(num[d]);
        r->comac[d] = sx[d] > 0 && sy[d] > 0 ? clamp01(a2 / (sx[d] * sy[d])) : NAN;
    }
    free(x), free(y), free(num), free(sx), free(sy);
    return EMA_OK;
}

static ema_status check_set(const ema_mode_set *s, const char *name, ema_error *err)
{
    if (!s || s->n_modes == 0 || !s->modes)
        return ema_fail(err, EMA_EINVAL, "mode set %s has no modes", name);
    if (s->n_dof == 0 || !s->dof_node || !s->dof_dir)
        return ema_fail(err, EMA_EINVAL, "mode set %s has no DOFs", name);
    return EMA_OK;
}

ema_status ema_mac_compute(const ema_mode_set *a, const ema_mode_set *b,
                           const ema_mac_config *cfg_in, ema_mac_result **out, ema_error *err)
{
    *out = NULL;
    ema_mac_config cfg;
    if (cfg_in)
        cfg = *cfg_in;
    else
        ema_mac_config_default(&cfg);
    ema_status st = check_set(a, "A", err);
    if (st)
        return st;
    if (b && (st = check_set(b, "B", err)))
        return st;
    if (!(cfg.threshold >= 0 && cfg.threshold <= 1))
        return ema_fail(err, EMA_EINVAL, "MAC threshold %g: expected [0, 1]", cfg.threshold);
    if (!(cfg.angle_tol_deg > 0 && cfg.angle_tol_deg <= 180))
        return ema_fail(err, EMA_EINVAL, "angle tolerance %g deg: expected (0, 180]",
                        cfg.angle_tol_deg);
    if (!(cfg.doublet_rel_tol >= 0 && cfg.doublet_rel_tol < 1))
        return ema_fail(err, EMA_EINVAL, "doublet tolerance %g: expected [0, 1)",
                        cfg.doublet_rel_tol);
    if ((int)cfg.match < EMA_MAC_MATCH_AUTO || (int)cfg.match > EMA_MAC_MATCH_GEOMETRY)
        return ema_fail(err, EMA_EINVAL, "unknown DOF matching %d", (int)cfg.match);
    if (cfg.parts && cfg.parts[0] && a->n_points == 0)
        return ema_fail(err, EMA_EINVAL, "parts \"%s\" selected but mode set A has no points "
                        "table (no part per node)", cfg.parts);
    int automac = b == NULL;
    const ema_mode_set *bb = automac ? a : b;
    ema_mac_match how = cfg.match;
    if (automac)
        how = EMA_MAC_MATCH_NODE;
    else if (how == EMA_MAC_MATCH_AUTO)
        how = has_full_geometry(a) && has_full_geometry(b) ? EMA_MAC_MATCH_GEOMETRY
                                                          : EMA_MAC_MATCH_NODE;
    if (how == EMA_MAC_MATCH_GEOMETRY && (!has_full_geometry(a) || !has_full_geometry(bb)))
        return ema_fail(err, EMA_EINVAL, "geometry matching needs a part and an angle for every "
                        "DOF of both sets (points table)");
    dof_map m = {0};
    if ((st = match_dofs(a, bb, &cfg, how, &m, err))) {
        dof_map_free(&m);
        return st;
    }
    size_t nd = m.n, na = a->n_modes, nb = bb->n_modes;
    ema_mac_result *r = ema_calloc(1, sizeof *r);
    double complex *va = gather(a, m.ja, NULL, nd), *vb = gather(bb, m.jb, m.sign, nd);
    double *score = ema_calloc(na * nb, sizeof *score);
    long *col = ema_calloc(na, sizeof *col);
    unsigned char *is_sub = ema_calloc(na * nb, 1);
    if (r) {
        r->mac = ema_calloc(na * nb, sizeof *r->mac);
        r->doublet_a = ema_calloc(na, sizeof(int));
        r->doublet_b = ema_calloc(nb, sizeof(int));
        r->dof_node_a = ema_calloc(nd, sizeof(int));
        r->dof_node_b = ema_calloc(nd, sizeof(int));
        r->dof_dir = ema_calloc(nd, sizeof(int));
    }
    if (!r || !va || !vb || !score || !col || !is_sub || !r->mac || !r->doublet_a ||
        !r->doublet_b || !r->dof_node_a || !r->dof_node_b || !r->dof_dir) {
        st = ema_fail(err, EMA_ENOMEM, "MAC of %zu x %zu modes: out of memory", na, nb);
        goto done;
    }
    r->n_a = na;
    r->n_b = nb;
    r->n_dof = nd;
    r->match = how;
    for (size_t d = 0; d < nd; d++) {
        r->dof_node_a[d] = a->dof_node[m.ja[d]];
        r->dof_node_b[d] = bb->dof_node[m.jb[d]];
        r->dof_dir[d] = a->dof_dir[m.ja[d]];
    }
    for (size_t i = 0; i < na; i++)
        r->doublet_a[i] = -1;
    for (size_t j = 0; j < nb; j++)
        r->doublet_b[j] = -1;
    if (!automac && cfg.doublets) {
        ema_mac_doublets(a, cfg.doublet_rel_tol, r->doublet_a);
        ema_mac_doublets(b, cfg.doublet_rel_tol, r->doublet_b);
    }
    for (size_t j = 0; j < nb; j++)
        for (size_t i = 0; i < na; i++) {
            const double complex *x = va + i * nd, *y = vb + j * nd;
            double v;
            if (r->doublet_b[j] >= 0) {
                v = ema_mac_subspace(x, y, vb + (size_t)r->doublet_b[j] * nd, nd, NULL);
                is_sub[i + j * na] = 1;
            } else if (r->doublet_a[i] >= 0) {
                v = ema_mac_subspace(y, x, va + (size_t)r->doublet_a[i] * nd, nd, NULL);
                is_sub[i + j * na] = 1;
            } else {
                v = ema_mac_value(x, y, nd);
            }
            r->mac[i + j * na] = v;
            score[i + j * na] = isfinite(v) ? v : 0;
            /* Inside a doublet the subspace MAC is the same for both members: the plain MAC,
             * with a weight far below any MAC difference that matters, decides which member
             * pairs with which (the split modes of a doublet that is not resolved still have
             * an orientation; for a degenerate one any choice is right). */
            if (is_sub[i + j * na]) {
                double plain = ema_mac_value(x, y, nd);
                if (isfinite(plain))
                    score[i + j * na] += 1e-6 * plain;
            }
        }
    if (!automac) {
        if ((st = ema_mac_assign(score, na, nb, col, err)))
            goto done;
        size_t np = na < nb ? na : nb;
        r->pairs = ema_calloc(np, sizeof *r->pairs);
        if (!r->pairs) {
            st = ema_fail(err, EMA_ENOMEM, "MAC pairs: out of memory");
            goto done;
        }
        for (size_t i = 0; i < na; i++) {
            if (col[i] < 0)
                continue;
            size_t j = (size_t)col[i];
            ema_mac_pair *p = &r->pairs[r->n_pairs++];
            p->a = i;
            p->b = j;
            p->index_a = a->modes[i].index;
            p->index_b = b->modes[j].index;
            p->f_a_hz = a->modes[i].frequency_hz;
            p->f_b_hz = b->modes[j].frequency_hz;
            p->df_pct = 100.0 * (p->f_b_hz - p->f_a_hz) / p->f_a_hz;
            p->mac = r->mac[i + j * na];
            p->below = !(p->mac >= cfg.threshold);
            p->doublet = is_sub[i + j * na];
        }
        if ((st = comac(r, va, vb, nd, err)))
            goto done;
    }
done:
    free(va);
    free(vb);
    free(score);
    free(col);
    free(is_sub);
    dof_map_free(&m);
    if (st) {
        ema_mac_result_free(r);
        return st;
    }
    *out = r;
    return EMA_OK;
}

ema_status ema_mac_write_csv(const char *path, const ema_mode_set *a, const ema_mode_set *b,
                             const ema_mac_result *r, ema_error *err)
{
    ema_outfile of;
    ema_status st = ema_outfile_open(&of, path, err);
    if (st)
        return st;
    fprintf(of.fp, "f_a_hz\\f_b_hz");
    for (size_t j = 0; j < r->n_b; j++)
        fprintf(of.fp, ",%.6g", b->modes[j].frequency_hz);
    fputc('\n', of.fp);
    for (size_t i = 0; i < r->n_a; i++) {
        fprintf(of.fp, "%.6g", a->modes[i].frequency_hz);
        for (size_t j = 0; j < r->n_b; j++) {
            double v = r->mac[i + j * r->n_a];
            if (isfinite(v))
                fprintf(of.fp, ",%.6f", v);
            else
                fprintf(of.fp, ",");
        }
        fputc('\n', of.fp);
    }
    return ema_outfile_commit(&of, err);
}

ema_status ema_mac_write_pairs_csv(const char *path, const ema_mac_result *r, ema_error *err)
{
    ema_outfile of;
    ema_status st = ema_outfile_open(&of, path, err);
    if (st)
        return st;
    fprintf(of.fp, "index_a,f_a_hz,index_b,f_b_hz,df_pct,mac,below_threshold,doublet\n");
    for (size_t p = 0; p < r->n_pairs; p++) {
        const ema_mac_pair *q = &r->pairs[p];
        char v[32] = "";
        if (isfinite(q->mac))
            snprintf(v, sizeof v, "%.6f", q->mac);
        fprintf(of.fp, "%d,%.6g,%d,%.6g,%.4f,%s,%d,%d\n", q->index_a, q->f_a_hz, q->index_b,
                q->f_b_hz, q->df_pct, v, q->below, q->doublet);
    }
    return ema_outfile_commit(&of, err);
}
