/* Allocation of FRF sets and mode sets, and their point tables. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ema/frfset.h"
#include "ema/modes.h"
#include "internal.h"

ema_status ema_frf_set_alloc(ema_frf_set **out, size_t n_freq, size_t n_frf, int with_coherence,
                             ema_error *err)
{
    *out = NULL;
    if (n_freq == 0 || n_frf == 0)
        return ema_fail(err, EMA_EINVAL, "FRF set of %zu lines x %zu FRFs: expected both >= 1",
                        n_freq, n_frf);
    ema_frf_set *s = ema_calloc(1, sizeof *s);
    if (!s)
        return ema_fail(err, EMA_ENOMEM, "FRF set: out of memory");
    s->n_freq = n_freq;
    s->n_frf = n_frf;
    s->df_hz = 1.0;
    size_t n = n_freq * n_frf;
    if (n / n_frf != n_freq) {
        free(s);
        return ema_fail(err, EMA_ENOMEM, "FRF set of %zu x %zu values: too large", n_freq, n_frf);
    }
    s->h = ema_calloc(n, sizeof *s->h);
    s->coherence = with_coherence ? ema_calloc(n, sizeof *s->coherence) : NULL;
    s->resp_node = ema_calloc(n_frf, sizeof(int));
    s->resp_dir = ema_calloc(n_frf, sizeof(int));
    s->ref_node = ema_calloc(n_frf, sizeof(int));
    s->ref_dir = ema_calloc(n_frf, sizeof(int));
    if (!s->h || (with_coherence && !s->coherence) || !s->resp_node || !s->resp_dir ||
        !s->ref_node || !s->ref_dir) {
        ema_frf_set_free(s);
        return ema_fail(err, EMA_ENOMEM, "FRF set of %zu x %zu values: out of memory", n_freq,
                        n_frf);
    }
    *out = s;
    return EMA_OK;
}

void ema_frf_set_free(ema_frf_set *s)
{
    if (!s)
        return;
    free(s->h);
    free(s->coherence);
    free(s->resp_node);
    free(s->resp_dir);
    free(s->ref_node);
    free(s->ref_dir);
    free(s->points);
    free(s);
}

static const char *const frf_type_names[] = {"accelerance", "mobility", "receptance"};

const char *ema_frf_type_name(ema_frf_type type)
{
    if ((int)type < 0 || (int)type > 2)
        return "unknown";
    return frf_type_names[type];
}

int ema_frf_type_parse(const char *name, ema_frf_type *type)
{
    for (int i = 0; i < 3; i++)
        if (name && strcmp(name, frf_type_names[i]) == 0) {
            *type = (ema_frf_type)i;
            return 0;
        }
    return -1;
}

static ema_status copy_points(ema_point **dst, size_t *dst_n, const ema_point *src, size_t n,
                              ema_error *err)
{
    ema_point *p = NULL;
    if (n) {
        p = ema_calloc(n, sizeof *p);
        if (!p)
            return ema_fail(err, EMA_ENOMEM, "point table: out of memory");
        memcpy(p, src, n * sizeof *p);
    }
    free(*dst);
    *dst = p;
    *dst_n = n;
    return EMA_OK;
}

static const ema_point *find_point(const ema_point *p, size_t n, int node)
{
    for (size_t i = 0; i < n; i++)
        if (p[i].node == node)
            return &p[i];
    return NULL;
}

ema_status ema_frf_set_set_points(ema_frf_set *set, const ema_point *points, size_t n,
                                  ema_error *err)
{
    return copy_points(&set->points, &set->n_points, points, n, err);
}

const ema_point *ema_frf_set_point(const ema_frf_set *set, int node)
{
    return find_point(set->points, set->n_points, node);
}

ema_status ema_mode_set_alloc(ema_mode_set **out, size_t n_modes, size_t n_dof, ema_error *err)
{
    *out = NULL;
    if (n_dof == 0)
        return ema_fail(err, EMA_EINVAL, "mode set with no DOF");
    ema_mode_set *s = ema_calloc(1, sizeof *s);
    if (!s)
        return ema_fail(err, EMA_ENOMEM, "mode set: out of memory");
    s->n_modes = n_modes;
    s->n_dof = n_dof;
    s->modes = ema_calloc(n_modes, sizeof *s->modes);
    s->dof_node = ema_calloc(n_dof, sizeof(int));
    s->dof_dir = ema_calloc(n_dof, sizeof(int));
    if (!s->modes || !s->dof_node || !s->dof_dir) {
        ema_mode_set_free(s);
        return ema_fail(err, EMA_ENOMEM, "mode set: out of memory");
    }
    for (size_t i = 0; i < n_modes; i++) {
        ema_mode *m = &s->modes[i];
        m->index = (int)i + 1;
        m->mpc = NAN;
        m->mpd_deg = NAN;
        m->n = -1;
        m->frequency_uncertainty_hz = NAN;
        m->damping_uncertainty = NAN;
        m->contaminated = -1;
        m->shape = ema_calloc(n_dof, sizeof *m->shape);
        if (!m->shape) {
            ema_mode_set_free(s);
            return ema_fail(err, EMA_ENOMEM, "mode set: out of memory");
        }
    }
    *out = s;
    return EMA_OK;
}

void ema_mode_set_free(ema_mode_set *s)
{
    if (!s)
        return;
    if (s->modes)
        for (size_t i = 0; i < s->n_modes; i++)
            free(s->modes[i].shape);
    free(s->modes);
    free(s->dof_node);
    free(s->dof_dir);
    free(s->points);
    free(s->excluded_frfs);
    free(s->excluded_dof_node);
    free(s->excluded_dof_dir);
    free(s);
}

ema_status ema_mode_set_set_points(ema_mode_set *set, const ema_point *points, size_t n,
                                   ema_error *err)
{
    return copy_points(&set->points, &set->n_points, points, n, err);
}

const ema_point *ema_mode_set_point(const ema_mode_set *set, int node)
{
    return find_point(set->points, set->n_points, node);
}
