/* The `ema-modes-1` JSON file: reading with JSON-path error details, atomic writing.
 * See docs/formats.md, section "ema-modes-1". */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ema/modes.h"
#include "internal.h"
#include "json_util.h"

#define FORMAT_NAME "ema-modes-1"

static const char *const family_names[] = {"same-direction", "opposite-direction"};

static int family_ok(const char *s)
{
    return s[0] == '\0' || strcmp(s, family_names[0]) == 0 || strcmp(s, family_names[1]) == 0;
}

static int frf_type_ok(const char *s)
{
    return s[0] == '\0' || strcmp(s, "accelerance") == 0 || strcmp(s, "mobility") == 0 ||
           strcmp(s, "receptance") == 0;
}

/* Copy an optional string member into a fixed buffer; too long or wrong type is EMA_EFORMAT. */
static ema_status opt_fixed_string(const json_t *obj, const char *where, const char *key,
                                   char *dst, size_t cap, ema_error *err)
{
    const char *s = NULL;
    int present;
    ema_status st = ema_json_opt_string(obj, where, key, &s, &present, err);
    if (st)
        return st;
    if (!present) {
        dst[0] = '\0';
        return EMA_OK;
    }
    if (strlen(s) >= cap)
        return ema_fail(err, EMA_EFORMAT, "%s%s%s: expected a string of at most %zu characters",
                        where, where[0] ? "." : "", key, cap - 1);
    ema_strlcpy(dst, s, cap);
    return EMA_OK;
}

/* Optional direction name (default radial). */
static ema_status opt_direction(const json_t *obj, const char *where, int *code, ema_error *err)
{
    const char *s = NULL;
    int present;
    ema_status st = ema_json_opt_string(obj, where, "direction", &s, &present, err);
    if (st)
        return st;
    *code = EMA_DIR_RADIAL;
    if (present && ema_direction_parse(s, code) != 0)
        return ema_fail(err, EMA_EFORMAT,
                        "%s.direction: \"%s\": expected radial, tangential, axial (optionally "
                        "signed) or scalar",
                        where, s);
    return EMA_OK;
}

static ema_status read_points(const json_t *root, ema_mode_set *set, ema_error *err)
{
    json_t *arr = json_object_get(root, "points");
    if (!arr)
        return EMA_OK;
    if (!json_is_array(arr))
        return ema_fail(err, EMA_EFORMAT, "points: expected an array");
    size_t n = json_array_size(arr);
    if (n == 0)
        return EMA_OK;
    ema_point *p = ema_calloc(n, sizeof *p);
    if (!p)
        return ema_fail(err, EMA_ENOMEM, "points: out of memory");
    ema_status st = EMA_OK;
    for (size_t i = 0; i < n && st == EMA_OK; i++) {
        char where[48];
        snprintf(where, sizeof where, "points[%zu]", i);
        json_t *o = json_array_get(arr, i);
        if (!json_is_object(o)) {
            st = ema_fail(err, EMA_EFORMAT, "%s: expected an object", where);
            break;
        }
        long long node;
        if ((st = ema_json_get_int(o, where, "node", &node, err)))
            break;
        if (node < 1 || node > 2147483647LL) {
            st = ema_fail(err, EMA_EFORMAT, "%s.node: expected an integer >= 1", where);
            break;
        }
        p[i].node = (int)node;
        for (size_t j = 0; j < i; j++)
            if (p[j].node == p[i].node) {
                st = ema_fail(err, EMA_EFORMAT, "%s.node: node %d already in points[%zu]", where,
                              p[i].node, j);
                break;
            }
        if (st)
            break;
        if ((st = opt_fixed_string(o, where, "label", p[i].label, sizeof p[i].label, err)))
            break;
        if ((st = opt_fixed_string(o, where, "part", p[i].part, sizeof p[i].part, err)))
            break;
        int present;
        p[i].angle_deg = NAN;
        if ((st = ema_json_opt_number(o, where, "angle_deg", &p[i].angle_deg, &present, err)))
            break;
        st = opt_direction(o, where, &p[i].direction, err);
    }
    if (st == EMA_OK)
        st = ema_mode_set_set_points(set, p, n, err);
    free(p);
    return st;
}

/* Read the shape of mode k. For k == 0 it defines the set's DOFs; later shapes must cover the
 * same DOFs (in any order). */
static ema_status read_shape(const json_t *mo, const char *where, ema_mode_set *set, size_t k,
                             ema_error *err)
{
    json_t *arr;
    ema_status st = ema_json_get_array(mo, where, "shape", &arr, err);
    if (st)
        return st;
    size_t n = json_array_size(arr);
    if (n != set->n_dof) {
        if (k == 0)
            return ema_fail(err, EMA_EINTERNAL, "%s.shape: size changed", where);
        return ema_fail(err, EMA_EFORMAT,
                        "%s.shape: %zu entries, expected %zu (every mode must have the DOFs of "
                        "modes[0])",
                        where, n, set->n_dof);
    }
    ema_mode *m = &set->modes[k];
    unsigned char *seen = ema_calloc(n, 1);
    if (!seen)
        return ema_fail(err, EMA_ENOMEM, "%s.shape: out of memory", where);
    for (size_t i = 0; i < n; i++) {
        char w[80];
        snprintf(w, sizeof w, "%s.shape[%zu]", where, i);
        json_t *e = json_array_get(arr, i);
        if (!json_is_object(e)) {
            st = ema_fail(err, EMA_EFORMAT, "%s: expected an object {node, re, im}", w);
            break;
        }
        long long node;
        double re, im;
        int dir;
        if ((st = ema_json_get_int(e, w, "node", &node, err)) ||
            (st = ema_json_get_number(e, w, "re", &re, err)) ||
            (st = ema_json_get_number(e, w, "im", &im, err)) ||
            (st = opt_direction(e, w, &dir, err)))
            break;
        if (node < 1 || node > 2147483647LL) {
            st = ema_fail(err, EMA_EFORMAT, "%s.node: expected an integer >= 1", w);
            break;
        }
        size_t j;
        if (k == 0) {
            for (j = 0; j < i; j++)
                if (set->dof_node[j] == (int)node && set->dof_dir[j] == dir)
                    break;
            if (j < i) {
                st = ema_fail(err, EMA_EFORMAT, "%s.node: node %lld %s already in shape[%zu]", w,
                              node, ema_direction_name(dir), j);
                break;
            }
            j = i;
            set->dof_node[j] = (int)node;
            set->dof_dir[j] = dir;
        } else {
            /* Same position first (the usual case), then a search. */
            j = i;
            if (!(set->dof_node[j] == (int)node && set->dof_dir[j] == dir))
                for (j = 0; j < n; j++)
                    if (set->dof_node[j] == (int)node && set->dof_dir[j] == dir)
                        break;
            if (j == n) {
                st = ema_fail(err, EMA_EFORMAT,
                              "%s.node: node %lld %s is not a DOF of modes[0] (every mode must "
                              "have the same DOFs)",
                              w, node, ema_direction_name(dir));
                break;
            }
            if (seen[j]) {
                st = ema_fail(err, EMA_EFORMAT, "%s.node: node %lld %s appears twice", w, node,
                              ema_direction_name(dir));
                break;
            }
        }
        seen[j] = 1;
        m->shape[j] = re + I * im;
    }
    free(seen);
    return st;
}

static ema_status read_mode(const json_t *mo, const char *where, ema_mode_set *set, size_t k,
                            ema_error *err)
{
    ema_mode *m = &set->modes[k];
    if (!json_is_object(mo))
        return ema_fail(err, EMA_EFORMAT, "%s: expected an object", where);
    long long idx = (long long)k + 1;
    int present;
    ema_status st = ema_json_opt_int(mo, where, "index", &idx, &present, err);
    if (st)
        return st;
    if (idx < 1 || idx > 2147483647LL)
        return ema_fail(err, EMA_EFORMAT, "%s.index: expected an integer >= 1", where);
    m->index = (int)idx;
    if ((st = ema_json_get_number(mo, where, "frequency_hz", &m->frequency_hz, err)))
        return st;
    if (!(m->frequency_hz > 0))
        return ema_fail(err, EMA_EFORMAT, "%s.frequency_hz: expected a number > 0", where);
    if ((st = ema_json_get_number(mo, where, "damping_ratio", &m->damping_ratio, err)))
        return st;
    if (!(m->damping_ratio >= 0 && m->damping_ratio < 1))
        return ema_fail(err, EMA_EFORMAT, "%s.damping_ratio: expected a number in [0, 1)", where);
    if ((st = ema_json_opt_number(mo, where, "mpc", &m->mpc, &present, err)))
        return st;
    if (present && !(m->mpc >= 0 && m->mpc <= 1))
        return ema_fail(err, EMA_EFORMAT, "%s.mpc: expected a number in [0, 1]", where);
    if ((st = ema_json_opt_number(mo, where, "mpd_deg", &m->mpd_deg, &present, err)))
        return st;
    if (present && !(m->mpd_deg >= 0 && m->mpd_deg <= 180))
        return ema_fail(err, EMA_EFORMAT, "%s.mpd_deg: expected a number of degrees in [0, 180]",
                        where);
    if ((st = opt_fixed_string(mo, where, "family", m->family, sizeof m->family, err)))
        return st;
    if (!family_ok(m->family))
        return ema_fail(err, EMA_EFORMAT,
                        "%s.family: \"%s\": expected \"same-direction\" or \"opposite-direction\"",
                        where, m->family);
    long long n = -1;
    if ((st = ema_json_opt_int(mo, where, "n", &n, &present, err)))
        return st;
    if (present && (n < 0 || n > 100000))
        return ema_fail(err, EMA_EFORMAT, "%s.n: expected an integer >= 0", where);
    m->n = (int)n;
    if ((st = ema_json_opt_number(mo, where, "frequency_uncertainty_hz",
                                  &m->frequency_uncertainty_hz, &present, err)))
        return st;
    if (present && !(m->frequency_uncertainty_hz >= 0))
        return ema_fail(err, EMA_EFORMAT, "%s.frequency_uncertainty_hz: expected a number >= 0",
                        where);
    if ((st = ema_json_opt_number(mo, where, "damping_uncertainty", &m->damping_uncertainty,
                                  &present, err)))
        return st;
    if (present && !(m->damping_uncertainty >= 0))
        return ema_fail(err, EMA_EFORMAT, "%s.damping_uncertainty: expected a number >= 0", where);
    json_t *ct = json_object_get(mo, "contaminated");
    if (ct) {
        if (!json_is_boolean(ct))
            return ema_fail(err, EMA_EFORMAT, "%s.contaminated: expected true or false", where);
        m->contaminated = json_is_true(ct);
    }
    return read_shape(mo, where, set, k, err);
}

/* Optional DOF direction under a given key (default radial). */
static ema_status opt_direction_key(const json_t *obj, const char *where, const char *key,
                                    int *code, ema_error *err)
{
    const char *s = NULL;
    int present;
    ema_status st = ema_json_opt_string(obj, where, key, &s, &present, err);
    if (st)
        return st;
    *code = EMA_DIR_RADIAL;
    if (present && ema_direction_parse(s, code) != 0)
        return ema_fail(err, EMA_EFORMAT,
                        "%s.%s: \"%s\": expected radial, tangential, axial (optionally signed) "
                        "or scalar",
                        where, key, s);
    return EMA_OK;
}

static ema_status get_node(const json_t *o, const char *where, const char *key, int *node,
                           ema_error *err)
{
    long long v;
    ema_status st = ema_json_get_int(o, where, key, &v, err);
    if (st)
        return st;
    if (v < 1 || v > 2147483647LL)
        return ema_fail(err, EMA_EFORMAT, "%s.%s: expected an integer >= 1", where, key);
    *node = (int)v;
    return EMA_OK;
}

/* The optional keys of where the modes come from: route, ring_points, excluded_frfs,
 * excluded_dofs. */
static ema_status read_provenance(const json_t *root, ema_mode_set *set, ema_error *err)
{
    ema_status st = opt_fixed_string(root, "", "route", set->route, sizeof set->route, err);
    if (st)
        return st;
    long long rp = 0;
    int present;
    if ((st = ema_json_opt_int(root, "", "ring_points", &rp, &present, err)))
        return st;
    if (present && (rp < 0 || rp > 1000000))
        return ema_fail(err, EMA_EFORMAT, "ring_points: expected an integer >= 0");
    set->ring_points = (int)rp;
    json_t *arr = json_object_get(root, "excluded_frfs");
    if (arr) {
        if (!json_is_array(arr))
            return ema_fail(err, EMA_EFORMAT, "excluded_frfs: expected an array");
        size_t n = json_array_size(arr);
        set->excluded_frfs = ema_calloc(n ? n : 1, sizeof *set->excluded_frfs);
        if (!set->excluded_frfs)
            return ema_fail(err, EMA_ENOMEM, "excluded_frfs: out of memory");
        for (size_t i = 0; i < n; i++) {
            char where[48];
            snprintf(where, sizeof where, "excluded_frfs[%zu]", i);
            json_t *o = json_array_get(arr, i);
            ema_excluded_frf *x = &set->excluded_frfs[i];
            if (!json_is_object(o))
                return ema_fail(err, EMA_EFORMAT, "%s: expected an object", where);
            x->roughness = NAN;
            x->median_coherence = NAN;
            if ((st = get_node(o, where, "response", &x->resp_node, err)) ||
                (st = get_node(o, where, "reference", &x->ref_node, err)) ||
                (st = opt_direction_key(o, where, "response_direction", &x->resp_dir, err)) ||
                (st = opt_direction_key(o, where, "reference_direction", &x->ref_dir, err)) ||
                (st = opt_fixed_string(o, where, "reason", x->reason, sizeof x->reason, err)) ||
                (st = ema_json_opt_number(o, where, "roughness", &x->roughness, &present, err)))
                return st;
            if (present && !(x->roughness >= 0))
                return ema_fail(err, EMA_EFORMAT, "%s.roughness: expected a number >= 0", where);
            if ((st = ema_json_opt_number(o, where, "median_coherence", &x->median_coherence,
                                          &present, err)))
                return st;
            if (present && !(x->median_coherence >= 0 && x->median_coherence <= 1))
                return ema_fail(err, EMA_EFORMAT, "%s.median_coherence: expected a number in "
                                "[0, 1]", where);
            set->n_excluded_frfs++;
        }
    }
    arr = json_object_get(root, "excluded_dofs");
    if (arr) {
        if (!json_is_array(arr))
            return ema_fail(err, EMA_EFORMAT, "excluded_dofs: expected an array");
        size_t n = json_array_size(arr);
        set->excluded_dof_node = ema_calloc(n ? n : 1, sizeof *set->excluded_dof_node);
        set->excluded_dof_dir = ema_calloc(n ? n : 1, sizeof *set->excluded_dof_dir);
        if (!set->excluded_dof_node || !set->excluded_dof_dir)
            return ema_fail(err, EMA_ENOMEM, "excluded_dofs: out of memory");
        for (size_t i = 0; i < n; i++) {
            char where[48];
            snprintf(where, sizeof where, "excluded_dofs[%zu]", i);
            json_t *o = json_array_get(arr, i);
            if (!json_is_object(o))
                return ema_fail(err, EMA_EFORMAT, "%s: expected an object {node, direction}",
                                where);
            if ((st = get_node(o, where, "node", &set->excluded_dof_node[i], err)) ||
                (st = opt_direction_key(o, where, "direction", &set->excluded_dof_dir[i], err)))
                return st;
            set->n_excluded_dofs++;
        }
    }
    return EMA_OK;
}

ema_status ema_mode_set_copy_provenance(ema_mode_set *dst, const ema_mode_set *src,
                                        ema_error *err)
{
    free(dst->excluded_frfs);
    free(dst->excluded_dof_node);
    free(dst->excluded_dof_dir);
    dst->excluded_frfs = NULL;
    dst->excluded_dof_node = dst->excluded_dof_dir = NULL;
    dst->n_excluded_frfs = dst->n_excluded_dofs = 0;
    memcpy(dst->route, src->route, sizeof dst->route);
    dst->ring_points = src->ring_points;
    size_t nx = src->n_excluded_frfs, nd = src->n_excluded_dofs;
    if (nx) {
        if (!(dst->excluded_frfs = ema_calloc(nx, sizeof *dst->excluded_frfs)))
            return ema_fail(err, EMA_ENOMEM, "mode set: out of memory");
        memcpy(dst->excluded_frfs, src->excluded_frfs, nx * sizeof *src->excluded_frfs);
        dst->n_excluded_frfs = nx;
    }
    if (nd) {
        dst->excluded_dof_node = ema_calloc(nd, sizeof *dst->excluded_dof_node);
        dst->excluded_dof_dir = ema_calloc(nd, sizeof *dst->excluded_dof_dir);
        if (!dst->excluded_dof_node || !dst->excluded_dof_dir)
            return ema_fail(err, EMA_ENOMEM, "mode set: out of memory");
        memcpy(dst->excluded_dof_node, src->excluded_dof_node, nd * sizeof(int));
        memcpy(dst->excluded_dof_dir, src->excluded_dof_dir, nd * sizeof(int));
        dst->n_excluded_dofs = nd;
    }
    return EMA_OK;
}

static ema_status read_root(const json_t *root, ema_mode_set **out, ema_error *err)
{
    const char *fmt;
    ema_status st = ema_json_get_string(root, "", "format", &fmt, err);
    if (st)
        return st;
    if (strcmp(fmt, FORMAT_NAME) != 0)
        return ema_fail(err, EMA_EFORMAT, "format: \"%s\": expected \"" FORMAT_NAME "\"", fmt);
    json_t *modes;
    if ((st = ema_json_get_array(root, "", "modes", &modes, err)))
        return st;
    size_t n_modes = json_array_size(modes);
    if (n_modes == 0)
        return ema_fail(err, EMA_EFORMAT, "modes: expected at least one mode");
    /* The first mode's shape fixes the number of DOFs. */
    json_t *m0 = json_array_get(modes, 0), *s0;
    if (!json_is_object(m0))
        return ema_fail(err, EMA_EFORMAT, "modes[0]: expected an object");
    if ((st = ema_json_get_array(m0, "modes[0]", "shape", &s0, err)))
        return st;
    if (json_array_size(s0) == 0)
        return ema_fail(err, EMA_EFORMAT, "modes[0].shape: expected at least one entry");

    ema_mode_set *set;
    if ((st = ema_mode_set_alloc(&set, n_modes, json_array_size(s0), err)))
        return st;
    if ((st = opt_fixed_string(root, "", "method", set->method, sizeof set->method, err)) ||
        (st = opt_fixed_string(root, "", "frf_type", set->frf_type, sizeof set->frf_type, err)) ||
        (st = opt_fixed_string(root, "", "scaling", set->scaling, sizeof set->scaling, err)))
        goto fail;
    if (!frf_type_ok(set->frf_type)) {
        st = ema_fail(err, EMA_EFORMAT,
                      "frf_type: \"%s\": expected \"accelerance\", \"mobility\" or \"receptance\"",
                      set->frf_type);
        goto fail;
    }
    json_t *band = json_object_get(root, "band_hz");
    if (band) {
        if (!json_is_array(band) || json_array_size(band) != 2 ||
            !json_is_number(json_array_get(band, 0)) || !json_is_number(json_array_get(band, 1))) {
            st = ema_fail(err, EMA_EFORMAT, "band_hz: expected an array of two numbers [lo, hi]");
            goto fail;
        }
        set->band_hz[0] = json_number_value(json_array_get(band, 0));
        set->band_hz[1] = json_number_value(json_array_get(band, 1));
        if (!(set->band_hz[0] >= 0 && set->band_hz[1] >= set->band_hz[0] &&
              isfinite(set->band_hz[1]))) {
            st = ema_fail(err, EMA_EFORMAT, "band_hz: expected 0 <= lo <= hi, Hz");
            goto fail;
        }
    }
    if ((st = read_points(root, set, err)) || (st = read_provenance(root, set, err)))
        goto fail;
    for (size_t k = 0; k < n_modes; k++) {
        char where[32];
        snprintf(where, sizeof where, "modes[%zu]", k);
        if ((st = read_mode(json_array_get(modes, k), where, set, k, err)))
            goto fail;
    }
    *out = set;
    return EMA_OK;
fail:
    ema_mode_set_free(set);
    return st;
}

ema_status ema_modes_read(const char *path, ema_mode_set **out, ema_error *err)
{
    *out = NULL;
    if (!path)
        return ema_fail(err, EMA_EINVAL, "no input path");
    json_t *root;
    ema_status st = ema_json_load(path, &root, err);
    if (st)
        return st;
    st = read_root(root, out, err);
    json_decref(root);
    if (st)
        ema_error_prefix(err, "%s", path);
    return st;
}

/* ---- writing ---- */

static int set_new(json_t *obj, const char *key, json_t *v)
{
    return v ? json_object_set_new(obj, key, v) : -1;
}

/* Check everything the reader checks, so that a written file always reads back. */
static ema_status check_set(const ema_mode_set *s, ema_error *err)
{
    if (s->n_modes == 0 || !s->modes)
        return ema_fail(err, EMA_EINVAL, "mode set without modes: " FORMAT_NAME
                                         " holds at least one mode");
    if (s->n_dof == 0 || !s->dof_node || !s->dof_dir)
        return ema_fail(err, EMA_EINVAL, "mode set without DOFs");
    if (!frf_type_ok(s->frf_type))
        return ema_fail(err, EMA_EINVAL, "frf_type \"%s\": expected accelerance, mobility, "
                                         "receptance or \"\"", s->frf_type);
    if (!(s->band_hz[0] >= 0 && s->band_hz[1] >= s->band_hz[0] && isfinite(s->band_hz[1])))
        return ema_fail(err, EMA_EINVAL, "band_hz = [%g, %g]: expected 0 <= lo <= hi", s->band_hz[0],
                        s->band_hz[1]);
    for (size_t j = 0; j < s->n_dof; j++) {
        if (s->dof_dir[j] < -3 || s->dof_dir[j] > 3)
            return ema_fail(err, EMA_EINVAL, "DOF %zu: direction code %d: expected -3..3", j,
                            s->dof_dir[j]);
        if (s->dof_node[j] < 1)
            return ema_fail(err, EMA_EINVAL, "DOF %zu: node %d: expected >= 1", j, s->dof_node[j]);
        for (size_t i = 0; i < j; i++)
            if (s->dof_node[i] == s->dof_node[j] && s->dof_dir[i] == s->dof_dir[j])
                return ema_fail(err, EMA_EINVAL, "DOF %zu: node %d %s appears twice", j,
                                s->dof_node[j], ema_direction_name(s->dof_dir[j]));
    }
    if (memchr(s->route, '\0', sizeof s->route) == NULL || s->ring_points < 0)
        return ema_fail(err, EMA_EINVAL, "route or ring_points out of range");
    for (size_t i = 0; i < s->n_excluded_frfs; i++) {
        const ema_excluded_frf *x = &s->excluded_frfs[i];
        if (x->resp_node < 1 || x->ref_node < 1 || x->resp_dir < -3 || x->resp_dir > 3 ||
            x->ref_dir < -3 || x->ref_dir > 3 || memchr(x->reason, '\0', sizeof x->reason) == NULL)
            return ema_fail(err, EMA_EINVAL, "excluded_frfs[%zu]: a node < 1, a direction code "
                            "outside -3..3 or an unterminated reason", i);
        if (!isnan(x->roughness) && !(x->roughness >= 0 && isfinite(x->roughness)))
            return ema_fail(err, EMA_EINVAL, "excluded_frfs[%zu].roughness = %g: expected >= 0",
                            i, x->roughness);
        if (!isnan(x->median_coherence) && !(x->median_coherence >= 0 && x->median_coherence <= 1))
            return ema_fail(err, EMA_EINVAL, "excluded_frfs[%zu].median_coherence = %g: expected "
                            "[0, 1]", i, x->median_coherence);
    }
    for (size_t i = 0; i < s->n_excluded_dofs; i++)
        if (s->excluded_dof_node[i] < 1 || s->excluded_dof_dir[i] < -3 ||
            s->excluded_dof_dir[i] > 3)
            return ema_fail(err, EMA_EINVAL, "excluded_dofs[%zu]: node %d, direction code %d: "
                            "expected >= 1 and -3..3", i, s->excluded_dof_node[i],
                            s->excluded_dof_dir[i]);
    for (size_t i = 0; i < s->n_points; i++) {
        if (s->points[i].direction < -3 || s->points[i].direction > 3)
            return ema_fail(err, EMA_EINVAL, "points[%zu]: direction code %d: expected -3..3", i,
                            s->points[i].direction);
        if (s->points[i].node < 1)
            return ema_fail(err, EMA_EINVAL, "points[%zu].node = %d: expected >= 1", i,
                            s->points[i].node);
        for (size_t j = 0; j < i; j++)
            if (s->points[j].node == s->points[i].node)
                return ema_fail(err, EMA_EINVAL, "points[%zu]: node %d appears twice", i,
                                s->points[i].node);
    }
    for (size_t k = 0; k < s->n_modes; k++) {
        const ema_mode *m = &s->modes[k];
        if (!(m->frequency_hz > 0) || !isfinite(m->frequency_hz))
            return ema_fail(err, EMA_EINVAL, "modes[%zu].frequency_hz = %g: expected a finite "
                                             "number > 0", k, m->frequency_hz);
        if (!(m->damping_ratio >= 0 && m->damping_ratio < 1))
            return ema_fail(err, EMA_EINVAL, "modes[%zu].damping_ratio = %g: expected [0, 1)", k,
                            m->damping_ratio);
        if (!isnan(m->mpc) && !(m->mpc >= 0 && m->mpc <= 1))
            return ema_fail(err, EMA_EINVAL, "modes[%zu].mpc = %g: expected [0, 1] or NaN", k,
                            m->mpc);
        if (!isnan(m->mpd_deg) && !(m->mpd_deg >= 0 && m->mpd_deg <= 180))
            return ema_fail(err, EMA_EINVAL, "modes[%zu].mpd_deg = %g: expected [0, 180] or NaN",
                            k, m->mpd_deg);
        if (m->index < 1)
            return ema_fail(err, EMA_EINVAL, "modes[%zu].index = %d: expected >= 1", k, m->index);
        if (memchr(m->family, '\0', sizeof m->family) == NULL || !family_ok(m->family))
            return ema_fail(err, EMA_EINVAL, "modes[%zu].family: expected \"same-direction\", "
                                             "\"opposite-direction\" or \"\"", k);
        if (!m->shape)
            return ema_fail(err, EMA_EINVAL, "modes[%zu]: no shape", k);
        if (!isnan(m->frequency_uncertainty_hz) &&
            !(m->frequency_uncertainty_hz >= 0 && isfinite(m->frequency_uncertainty_hz)))
            return ema_fail(err, EMA_EINVAL, "modes[%zu].frequency_uncertainty_hz = %g: expected "
                            "a finite number >= 0 or NaN", k, m->frequency_uncertainty_hz);
        if (!isnan(m->damping_uncertainty) &&
            !(m->damping_uncertainty >= 0 && isfinite(m->damping_uncertainty)))
            return ema_fail(err, EMA_EINVAL, "modes[%zu].damping_uncertainty = %g: expected a "
                            "finite number >= 0 or NaN", k, m->damping_uncertainty);
        for (size_t j = 0; j < s->n_dof; j++)
            if (!isfinite(creal(m->shape[j])) || !isfinite(cimag(m->shape[j])))
                return ema_fail(err, EMA_EINVAL, "modes[%zu].shape[%zu]: NaN or Inf", k, j);
    }
    return EMA_OK;
}

static json_t *build_json(const ema_mode_set *s)
{
    json_t *root = json_object();
    if (!root)
        return NULL;
    int bad = 0;
    bad |= set_new(root, "format", json_string(FORMAT_NAME));
    bad |= set_new(root, "method", json_string(s->method));
    if (s->frf_type[0])
        bad |= set_new(root, "frf_type", json_string(s->frf_type));
    bad |= set_new(root, "band_hz", json_pack("[ff]", s->band_hz[0], s->band_hz[1]));
    if (s->scaling[0])
        bad |= set_new(root, "scaling", json_string(s->scaling));
    if (s->n_points) {
        json_t *pts = json_array();
        bad |= set_new(root, "points", pts);
        for (size_t i = 0; pts && i < s->n_points; i++) {
            const ema_point *p = &s->points[i];
            json_t *o = json_object();
            bad |= json_array_append_new(pts, o ? o : json_null());
            if (!o)
                break;
            bad |= set_new(o, "node", json_integer(p->node));
            bad |= set_new(o, "label", json_string(p->label));
            bad |= set_new(o, "part", json_string(p->part));
            if (isfinite(p->angle_deg))
                bad |= set_new(o, "angle_deg", json_real(p->angle_deg));
            bad |= set_new(o, "direction", json_string(ema_direction_name(p->direction)));
        }
    }
    if (s->route[0])
        bad |= set_new(root, "route", json_string(s->route));
    if (s->ring_points > 0)
        bad |= set_new(root, "ring_points", json_integer(s->ring_points));
    if (s->n_excluded_frfs) {
        json_t *arr = json_array();
        bad |= set_new(root, "excluded_frfs", arr);
        for (size_t i = 0; arr && i < s->n_excluded_frfs; i++) {
            const ema_excluded_frf *x = &s->excluded_frfs[i];
            json_t *o = json_object();
            bad |= json_array_append_new(arr, o ? o : json_null());
            if (!o)
                break;
            bad |= set_new(o, "response", json_integer(x->resp_node));
            if (x->resp_dir != EMA_DIR_RADIAL)
                bad |= set_new(o, "response_direction",
                               json_string(ema_direction_name(x->resp_dir)));
            bad |= set_new(o, "reference", json_integer(x->ref_node));
            if (x->ref_dir != EMA_DIR_RADIAL)
                bad |= set_new(o, "reference_direction",
                               json_string(ema_direction_name(x->ref_dir)));
            bad |= set_new(o, "reason", json_string(x->reason));
            if (!isnan(x->roughness))
                bad |= set_new(o, "roughness", json_real(x->roughness));
            if (!isnan(x->median_coherence))
                bad |= set_new(o, "median_coherence", json_real(x->median_coherence));
        }
    }
    if (s->n_excluded_dofs) {
        json_t *arr = json_array();
        bad |= set_new(root, "excluded_dofs", arr);
        for (size_t i = 0; arr && i < s->n_excluded_dofs; i++) {
            json_t *o = json_object();
            bad |= json_array_append_new(arr, o ? o : json_null());
            if (!o)
                break;
            bad |= set_new(o, "node", json_integer(s->excluded_dof_node[i]));
            if (s->excluded_dof_dir[i] != EMA_DIR_RADIAL)
                bad |= set_new(o, "direction",
                               json_string(ema_direction_name(s->excluded_dof_dir[i])));
        }
    }
    json_t *modes = json_array();
    bad |= set_new(root, "modes", modes);
    for (size_t k = 0; modes && k < s->n_modes && !bad; k++) {
        const ema_mode *m = &s->modes[k];
        json_t *o = json_object();
        bad |= json_array_append_new(modes, o ? o : json_null());
        if (!o)
            break;
        bad |= set_new(o, "index", json_integer(m->index));
        bad |= set_new(o, "frequency_hz", json_real(m->frequency_hz));
        bad |= set_new(o, "damping_ratio", json_real(m->damping_ratio));
        if (!isnan(m->mpc))
            bad |= set_new(o, "mpc", json_real(m->mpc));
        if (!isnan(m->mpd_deg))
            bad |= set_new(o, "mpd_deg", json_real(m->mpd_deg));
        if (m->family[0])
            bad |= set_new(o, "family", json_string(m->family));
        if (m->n >= 0)
            bad |= set_new(o, "n", json_integer(m->n));
        if (!isnan(m->frequency_uncertainty_hz))
            bad |= set_new(o, "frequency_uncertainty_hz", json_real(m->frequency_uncertainty_hz));
        if (!isnan(m->damping_uncertainty))
            bad |= set_new(o, "damping_uncertainty", json_real(m->damping_uncertainty));
        if (m->contaminated >= 0)
            bad |= set_new(o, "contaminated", json_boolean(m->contaminated));
        json_t *sh = json_array();
        bad |= set_new(o, "shape", sh);
        for (size_t j = 0; sh && j < s->n_dof && !bad; j++) {
            json_t *e = json_object();
            bad |= json_array_append_new(sh, e ? e : json_null());
            if (!e)
                break;
            bad |= set_new(e, "node", json_integer(s->dof_node[j]));
            bad |= set_new(e, "re", json_real(creal(m->shape[j])));
            bad |= set_new(e, "im", json_real(cimag(m->shape[j])));
            if (s->dof_dir[j] != EMA_DIR_RADIAL)
                bad |= set_new(e, "direction", json_string(ema_direction_name(s->dof_dir[j])));
        }
    }
    if (bad) {
        json_decref(root);
        return NULL;
    }
    return root;
}

ema_status ema_modes_write(const char *path, const ema_mode_set *set, ema_error *err)
{
    if (!path || !set)
        return ema_fail(err, EMA_EINVAL, "ema_modes_write: NULL argument");
    ema_status st = check_set(set, err);
    if (st) {
        ema_error_prefix(err, "%s", path);
        return st;
    }
    json_t *root = build_json(set);
    if (!root)
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory (or a label is not UTF-8)", path);
    st = ema_json_write(path, root, err);
    json_decref(root);
    return st;
}
