/* The in-plane tire model, parameter layer: the parameters and their ranges, the extensions'
 * names, fields and identified parameters, the damping law, and the ema-tire-1 file
 * (docs/tire-model.md). No solver lives here: the closed form, the per-harmonic problems, the
 * finite-difference paths and the transfer functions are in tire_effects.c and tire_fd.c, which
 * build on this file (tire_private.h). */
#include <math.h>
#include <stdio.h>
#include <stddef.h>
#include <string.h>

#include "ema/tire.h"
#include "internal.h"
#include "json_util.h"
#include "ema/tire_effects.h"

/* Reference values for the GL073A ADVANCE 16.00R20 at 790 kPa (docs/tire-model.md, "Default
 * parameters"): geometry from the tire's data, R and the tension from the belt geometry, the
 * remaining ratios from a least-squares fit of the closed form to the measured n = 1..8 / 1..10
 * families, the absolute scale from T = p b_belt R with b_belt = 0.330 m. */
void ema_tire_params_default(ema_tire_params *p)
{
    memset(p, 0, sizeof *p);
    p->outer_diameter_m = 1.320;
    p->section_width_m = 0.438;
    p->belt_radius_m = 0.630;
    p->pressure_pa = 790e3;
    p->tension_n = 164241.0;             /* 790e3 Pa * 0.330 m * 0.630 m */
    p->tread_mass_kg_per_m = 20.15;      /* 79.8 kg of tread and belt over 2 pi R = 3.958 m */
    p->bending_stiffness_n_m2 = 170.2;
    p->k1_n_per_m2 = 5.800e6;
    p->sidewall_mass_kg_per_m = 8.07;    /* 31.9 kg of sidewall moving radially */
    p->k2_n_per_m2 = 4.023e6;
    p->damping = EMA_TIRE_DAMPING_RAYLEIGH;
    p->alpha_per_s = 11.54;              /* least squares on the 18 measured damping ratios */
    p->beta_s = 3.347e-5;
    p->zeta0 = 0.02;
    for (int n = 0; n <= EMA_TIRE_MAX_N; n++) {
        p->zeta_same[n] = -1.0;
        p->zeta_opposite[n] = -1.0;
    }
    ema_tire_effect_defaults(p); /* effect = none: the paper's model */
}

static ema_status check_num(ema_error *err, const char *name, double v, double lo, int lo_open,
                            double hi, int hi_open, const char *expect)
{
    int ok = isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
    if (!ok)
        return ema_fail(err, EMA_EINVAL, "%s = %g: expected %s", name, v, expect);
    return EMA_OK;
}

ema_status ema_tire_params_check(const ema_tire_params *p, ema_error *err)
{
    if (!p)
        return ema_fail(err, EMA_EINVAL, "tire parameters: NULL");
    ema_status st;
#define CHK(field, lo, lo_open, hi, hi_open, expect)                                               \
    if ((st = check_num(err, #field, p->field, lo, lo_open, hi, hi_open, expect)) != EMA_OK)         \
        return st;
    CHK(outer_diameter_m, 0, 1, INFINITY, 0, "a finite number > 0");
    CHK(section_width_m, 0, 1, INFINITY, 0, "a finite number > 0");
    CHK(belt_radius_m, 0, 1, INFINITY, 0, "a finite number > 0");
    if (p->belt_radius_m > 0.5 * p->outer_diameter_m)
        return ema_fail(err, EMA_EINVAL,
                        "belt_radius_m = %g: expected <= outer_diameter_m / 2 = %g",
                        p->belt_radius_m, 0.5 * p->outer_diameter_m);
    CHK(pressure_pa, 0, 0, INFINITY, 0, "a finite number >= 0");
    CHK(tread_mass_kg_per_m, 0, 1, INFINITY, 0, "a finite number > 0");
    CHK(bending_stiffness_n_m2, 0, 0, INFINITY, 0, "a finite number >= 0");
    CHK(tension_n, 0, 0, INFINITY, 0, "a finite number >= 0");
    CHK(k1_n_per_m2, 0, 1, INFINITY, 0, "a finite number > 0");
    CHK(sidewall_mass_kg_per_m, 0, 1, INFINITY, 0, "a finite number > 0");
    CHK(k2_n_per_m2, 0, 1, INFINITY, 0, "a finite number > 0");
    CHK(alpha_per_s, 0, 0, INFINITY, 0, "a finite number >= 0");
    CHK(beta_s, 0, 0, INFINITY, 0, "a finite number >= 0");
    CHK(zeta0, 0, 0, 1, 1, "a damping ratio in [0, 1)");
#undef CHK
    if ((int)p->damping < EMA_TIRE_DAMPING_RAYLEIGH || (int)p->damping > EMA_TIRE_DAMPING_MODAL)
        return ema_fail(err, EMA_EINVAL, "damping = %d: expected rayleigh, stiffness or modal",
                        (int)p->damping);
    for (int n = 0; n <= EMA_TIRE_MAX_N; n++) {
        const double *tab[2] = {p->zeta_same, p->zeta_opposite};
        for (int f = 0; f < 2; f++) {
            double z = tab[f][n];
            if (!isfinite(z) || z >= 1.0)
                return ema_fail(err, EMA_EINVAL, "%s[%d] = %g: expected < 1 (< 0: not given)",
                                f ? "zeta_opposite" : "zeta_same", n, z);
        }
    }
    if (p->has_model &&
        ((int)p->model_solver < EMA_TIRE_SOLVER_DFT ||
         (int)p->model_solver > EMA_TIRE_SOLVER_CONTINUOUS ||
         (p->model_solver != EMA_TIRE_SOLVER_CONTINUOUS &&
          (p->model_segments < 3 || p->model_segments > ema_tire_max_segments(p->model_solver)))))
        return ema_fail(err, EMA_EINVAL, "model: solver %d with %d segments: expected continuous, "
                        "or dft / dense with 3..%d segments", (int)p->model_solver,
                        p->model_segments, EMA_TIRE_MAX_SEGMENTS_DFT);
    return ema_tire_effect_check(p, err);
}


/* ---- extensions: names, fields, the identified parameter, the "effect" object ---- */

static const char *const effect_names[EMA_TIRE_EFFECT_COUNT] = {
    "baseline",        "sidewall-distributed-mass", "sidewall-shear-coupling",
    "rim-flexibility", "tread-rotary-inertia",      "tangential-stiffness",
    "nonuniformity",   "sensor-mass"};

const char *ema_tire_effect_name(ema_tire_effect e)
{
    return (int)e >= 0 && e < EMA_TIRE_EFFECT_COUNT ? effect_names[e] : "?";
}

int ema_tire_effect_parse(const char *name, ema_tire_effect *e)
{
    if (!name)
        return -1;
    if (strcmp(name, "none") == 0) {
        *e = EMA_TIRE_EFFECT_NONE;
        return 0;
    }
    for (int i = 0; i < EMA_TIRE_EFFECT_COUNT; i++)
        if (strcmp(name, effect_names[i]) == 0) {
            *e = (ema_tire_effect)i;
            return 0;
        }
    return -1;
}

void ema_tire_effect_defaults(ema_tire_params *p)
{
    p->sidewall_chain_masses = 5;
    p->sidewall_mass_spread = 1.0;
    p->sidewall_shear_n = 2e4;
    p->rim_mass_kg = 60.0;
    p->hub_stiffness_n_per_m = 3e7;
    p->tread_gyration_radius_m = 0.015;
    p->tread_shear_stiffness_n = 5e4;
    p->membrane_stiffness_n = 5e7;
    p->tangential_stiffness_n_per_m2 = 1e6;
    p->nonuniformity_amplitude = 0.05;
    p->nonuniformity_order = 2;
    p->sensor_mass_kg = 0.5;
    p->nonuniformity_angle_deg = 0.0;
}

int ema_tire_effect_symmetric(ema_tire_effect e)
{
    return e != EMA_TIRE_EFFECT_NONUNIFORMITY && e != EMA_TIRE_EFFECT_SENSOR_MASS;
}

int ema_tire_effect_rim_moves(const ema_tire_params *p)
{
    return p && p->effect == EMA_TIRE_EFFECT_RIM_FLEXIBILITY;
}

/* ---- the fields of each effect ---- */

typedef struct {
    ema_tire_effect effect;
    const char *key;
    size_t offset;
    int is_int;
    double lo, hi; /* valid range */
    int lo_open, hi_open;
} field_info;

#define FD_(e, f, isint, lo, hi, lo_open, hi_open)                                                 \
    {e, #f, offsetof(ema_tire_params, f), isint, lo, hi, lo_open, hi_open}
static const field_info fields[] = {
    FD_(EMA_TIRE_EFFECT_SIDEWALL_DISTRIBUTED_MASS, sidewall_chain_masses, 1, 3, 15, 0, 0),
    FD_(EMA_TIRE_EFFECT_SIDEWALL_DISTRIBUTED_MASS, sidewall_mass_spread, 0, 0, 1, 1, 0),
    FD_(EMA_TIRE_EFFECT_SIDEWALL_SHEAR, sidewall_shear_n, 0, 0, INFINITY, 0, 1),
    FD_(EMA_TIRE_EFFECT_RIM_FLEXIBILITY, rim_mass_kg, 0, 0, INFINITY, 1, 1),
    FD_(EMA_TIRE_EFFECT_RIM_FLEXIBILITY, hub_stiffness_n_per_m, 0, 0, INFINITY, 1, 1),
    FD_(EMA_TIRE_EFFECT_TREAD_ROTARY_INERTIA, tread_gyration_radius_m, 0, 0, INFINITY, 1, 1),
    FD_(EMA_TIRE_EFFECT_TREAD_ROTARY_INERTIA, tread_shear_stiffness_n, 0, 0, INFINITY, 1, 1),
    FD_(EMA_TIRE_EFFECT_TANGENTIAL, membrane_stiffness_n, 0, 0, INFINITY, 1, 1),
    FD_(EMA_TIRE_EFFECT_TANGENTIAL, tangential_stiffness_n_per_m2, 0, 0, INFINITY, 0, 1),
    FD_(EMA_TIRE_EFFECT_NONUNIFORMITY, nonuniformity_amplitude, 0, 0, 1, 0, 1),
    FD_(EMA_TIRE_EFFECT_NONUNIFORMITY, nonuniformity_order, 1, 1, EMA_TIRE_MAX_N, 0, 0),
    FD_(EMA_TIRE_EFFECT_NONUNIFORMITY, nonuniformity_angle_deg, 0, -INFINITY, INFINITY, 1, 1),
    FD_(EMA_TIRE_EFFECT_SENSOR_MASS, sensor_mass_kg, 0, 0, INFINITY, 0, 1),
};
#undef FD_
#define N_FIELDS (sizeof fields / sizeof fields[0])

static double field_value(const ema_tire_params *p, const field_info *f)
{
    const char *base = (const char *)p + f->offset;
    if (f->is_int) {
        int v;
        memcpy(&v, base, sizeof v);
        return v;
    }
    double v;
    memcpy(&v, base, sizeof v);
    return v;
}

static void field_store(ema_tire_params *p, const field_info *f, double v)
{
    char *base = (char *)p + f->offset;
    if (f->is_int) {
        int i = (int)v;
        memcpy(base, &i, sizeof i);
    } else {
        memcpy(base, &v, sizeof v);
    }
}

ema_status ema_tire_effect_check(const ema_tire_params *p, ema_error *err)
{
    if ((int)p->effect < 0 || p->effect >= EMA_TIRE_EFFECT_COUNT)
        return ema_fail(err, EMA_EINVAL, "effect = %d: expected one of baseline, "
                        "sidewall-distributed-mass, sidewall-shear-coupling, rim-flexibility, "
                        "tread-rotary-inertia, tangential-stiffness, nonuniformity, sensor-mass",
                        (int)p->effect);
    for (size_t k = 0; k < N_FIELDS; k++) {
        const field_info *f = &fields[k];
        if (f->effect != p->effect)
            continue;
        double v = field_value(p, f);
        int ok = isfinite(v) && (f->lo_open ? v > f->lo : v >= f->lo) &&
                 (f->hi_open ? v < f->hi : v <= f->hi);
        if (ok && f->offset == offsetof(ema_tire_params, sidewall_chain_masses))
            ok = ((int)v % 2) == 1;
        if (!ok)
            return ema_fail(err, EMA_EINVAL, "%s = %g: expected %s%s%g, %g%s%s", f->key, v,
                            f->is_int ? "an integer in " : "a number in ", f->lo_open ? "(" : "[",
                            f->lo, f->hi, f->hi_open ? ")" : "]",
                            f->offset == offsetof(ema_tire_params, sidewall_chain_masses)
                                ? ", odd"
                                : "");
    }
    return EMA_OK;
}

static const ema_tire_effect_param_info pinfo[EMA_TIRE_EFFECT_COUNT] = {
    {NULL, NULL, 0, 0, 0},
    {"sidewall_mass_spread", "mu", 0.01, 1.0, 1},
    {"sidewall_shear_n", "G_s", 1.0, 1e7, 0},
    {"hub_stiffness_n_per_m", "k_hub", 1e5, 1e10, 0},
    {"tread_shear_stiffness_n", "kappa_GA", 1e3, 1e8, 0},
    {"tangential_stiffness_n_per_m2", "k_t", 1e3, 1e8, 0},
    {"nonuniformity_amplitude", "a", 1e-3, 0.5, 0},
    {"sensor_mass_kg", "m_a", 1e-3, 20.0, 0},
};

const ema_tire_effect_param_info *ema_tire_effect_param(ema_tire_effect e)
{
    if ((int)e <= 0 || e >= EMA_TIRE_EFFECT_COUNT)
        return NULL;
    return &pinfo[e];
}

static const field_info *param_field(ema_tire_effect e)
{
    const ema_tire_effect_param_info *pi = ema_tire_effect_param(e);
    if (!pi)
        return NULL;
    for (size_t k = 0; k < N_FIELDS; k++)
        if (fields[k].effect == e && strcmp(fields[k].key, pi->key) == 0)
            return &fields[k];
    return NULL;
}

double ema_tire_effect_param_get(const ema_tire_params *p)
{
    const field_info *f = param_field(p->effect);
    return f ? field_value(p, f) : NAN;
}

void ema_tire_effect_param_set(ema_tire_params *p, double value)
{
    const field_info *f = param_field(p->effect);
    if (f)
        field_store(p, f, value);
}

/* ---- ema-tire-1 "effect" object ---- */

static ema_status effect_json_read(const json_t *root, ema_tire_params *p, ema_error *err)
{
    json_t *o = json_object_get(root, "effect");
    if (!o)
        return EMA_OK;
    if (!json_is_object(o))
        return ema_fail(err, EMA_EFORMAT, "effect: expected an object {\"name\": ..., ...}");
    const char *name;
    ema_status st = ema_json_get_string(o, "effect", "name", &name, err);
    if (st)
        return st;
    ema_tire_effect e;
    if (ema_tire_effect_parse(name, &e))
        return ema_fail(err, EMA_EFORMAT, "effect.name: \"%s\": expected baseline, "
                        "sidewall-distributed-mass, sidewall-shear-coupling, rim-flexibility, "
                        "tread-rotary-inertia, tangential-stiffness, nonuniformity or "
                        "sensor-mass", name);
    for (size_t k = 0; k < N_FIELDS; k++) {
        const field_info *f = &fields[k];
        if (f->effect != e)
            continue;
        double v;
        int present = 0;
        if ((st = ema_json_opt_number(o, "effect", f->key, &v, &present, err)))
            return st;
        if (!present)
            continue;
        if (f->is_int && (v != floor(v) || fabs(v) > 1e6))
            return ema_fail(err, EMA_EFORMAT, "effect.%s: %g: expected an integer", f->key, v);
        field_store(p, f, v);
    }
    p->effect = e;
    return EMA_OK;
}

static json_t *effect_json(const ema_tire_params *p, int *oom)
{
    *oom = 0;
    if (p->effect == EMA_TIRE_EFFECT_NONE)
        return NULL;
    json_t *o = json_object();
    int bad = !o || json_object_set_new(o, "name", json_string(ema_tire_effect_name(p->effect)));
    for (size_t k = 0; k < N_FIELDS && !bad; k++) {
        const field_info *f = &fields[k];
        if (f->effect != p->effect)
            continue;
        double v = field_value(p, f);
        bad |= json_object_set_new(o, f->key, f->is_int ? json_integer((json_int_t)v)
                                                        : json_real(v));
    }
    if (bad) {
        json_decref(o);
        *oom = 1;
        return NULL;
    }
    return o;
}

/* ---- damping ---- */

double ema_tire_damping_ratio(const ema_tire_params *p, int family, int n, double f_hz)
{
    double w = 2.0 * M_PI * f_hz;
    switch (p->damping) {
    case EMA_TIRE_DAMPING_RAYLEIGH:
        return (w > 0 ? p->alpha_per_s / (2.0 * w) : 0.0) + 0.5 * p->beta_s * w;
    case EMA_TIRE_DAMPING_STIFFNESS:
        return 0.5 * p->beta_s * w;
    case EMA_TIRE_DAMPING_MODAL:
    default:
        if (n >= 0 && n <= EMA_TIRE_MAX_N) {
            double z = family ? p->zeta_opposite[n] : p->zeta_same[n];
            if (z >= 0)
                return z;
        }
        return p->zeta0;
    }
}

/* ---- ema-tire-1 ---- */

static const char *const damping_names[] = {"rayleigh", "stiffness", "modal"};

static ema_status read_table(const json_t *obj, const char *key, double *tab, ema_error *err)
{
    json_t *a = json_object_get(obj, key);
    if (!a)
        return EMA_OK;
    if (!json_is_array(a) || json_array_size(a) > EMA_TIRE_MAX_N + 1)
        return ema_fail(err, EMA_EFORMAT,
                        "damping.%s: expected an array of at most %d damping ratios indexed by n "
                        "(null where not given)", key, EMA_TIRE_MAX_N + 1);
    for (size_t i = 0; i < json_array_size(a); i++) {
        json_t *v = json_array_get(a, i);
        if (json_is_null(v))
            continue;
        if (!json_is_number(v) || !isfinite(json_number_value(v)) || json_number_value(v) < 0 ||
            json_number_value(v) >= 1)
            return ema_fail(err, EMA_EFORMAT,
                            "damping.%s[%zu]: expected a damping ratio in [0, 1) or null", key, i);
        tab[i] = json_number_value(v);
    }
    return EMA_OK;
}

/* ---- solvers' names and limits, node numbers ---- */

static const char *const solver_names[3] = {"dft", "dense", "continuous"};

const char *ema_tire_solver_name(ema_tire_solver s)
{
    return (int)s >= 0 && (int)s < 3 ? solver_names[s] : "?";
}

int ema_tire_solver_parse(const char *name, ema_tire_solver *s)
{
    for (int i = 0; name && i < 3; i++)
        if (strcmp(name, solver_names[i]) == 0) {
            *s = (ema_tire_solver)i;
            return 0;
        }
    return -1;
}

int ema_tire_max_segments(ema_tire_solver s)
{
    return s == EMA_TIRE_SOLVER_DENSE ? EMA_TIRE_MAX_SEGMENTS : EMA_TIRE_MAX_SEGMENTS_DFT;
}

int ema_tire_sidewall_node0(int n_segments)
{
    if (n_segments <= 1000)
        return EMA_TIRE_SIDEWALL_NODE0;
    int b = 10000;
    while (b <= n_segments && b < 1000000000)
        b *= 10;
    return b + 1;
}

int ema_tire_rim_node(int n_segments)
{
    if (n_segments <= 1000)
        return EMA_TIRE_RIM_NODE;
    return 2 * (ema_tire_sidewall_node0(n_segments) - 1) + 1;
}

/* the optional "model" object: the solver (and segments) the parameters were identified with */
static ema_status model_json_read(const json_t *root, ema_tire_params *p, ema_error *err)
{
    json_t *o = json_object_get(root, "model");
    if (!o)
        return EMA_OK;
    if (!json_is_object(o))
        return ema_fail(err, EMA_EFORMAT, "model: expected an object {\"solver\": ...}");
    const char *name;
    ema_status st = ema_json_get_string(o, "model", "solver", &name, err);
    if (st)
        return st;
    ema_tire_solver s;
    if (ema_tire_solver_parse(name, &s))
        return ema_fail(err, EMA_EFORMAT, "model.solver: \"%s\": expected \"continuous\", "
                        "\"dft\" or \"dense\"", name);
    double n = 0;
    int present = 0;
    if ((st = ema_json_opt_number(o, "model", "n_segments", &n, &present, err)))
        return st;
    if (s != EMA_TIRE_SOLVER_CONTINUOUS &&
        (!present || n != floor(n) || n < 3 || n > ema_tire_max_segments(s)))
        return ema_fail(err, EMA_EFORMAT, "model.n_segments: expected an integer 3..%d for "
                        "solver %s", ema_tire_max_segments(s), name);
    p->has_model = 1;
    p->model_solver = s;
    p->model_segments = s == EMA_TIRE_SOLVER_CONTINUOUS ? 0 : (int)n;
    return EMA_OK;
}

static ema_status parse(const json_t *root, ema_tire_params *p, ema_error *err)
{
    const char *fmt;
    ema_status st = ema_json_get_string(root, "", "format", &fmt, err);
    if (st)
        return st;
    if (strcmp(fmt, "ema-tire-1") != 0)
        return ema_fail(err, EMA_EFORMAT, "format: \"%s\": expected \"ema-tire-1\"", fmt);
    json_t *g;
    if ((st = ema_json_get_object(root, "", "geometry", &g, err)))
        return st;
    struct {
        const json_t *obj;
        const char *where, *key;
        double *dst;
    } num[] = {
        {g, "geometry", "outer_diameter_m", &p->outer_diameter_m},
        {g, "geometry", "section_width_m", &p->section_width_m},
        {g, "geometry", "belt_radius_m", &p->belt_radius_m},
        {g, "geometry", "pressure_pa", &p->pressure_pa},
        {root, "", "tread_mass_kg_per_m", &p->tread_mass_kg_per_m},
        {root, "", "bending_stiffness_n_m2", &p->bending_stiffness_n_m2},
        {root, "", "tension_n", &p->tension_n},
        {root, "", "k1_n_per_m2", &p->k1_n_per_m2},
        {root, "", "sidewall_mass_kg_per_m", &p->sidewall_mass_kg_per_m},
        {root, "", "k2_n_per_m2", &p->k2_n_per_m2},
    };
    for (size_t i = 0; i < sizeof num / sizeof num[0]; i++)
        if ((st = ema_json_get_number(num[i].obj, num[i].where, num[i].key, num[i].dst, err)))
            return st;
    json_t *d = json_object_get(root, "damping");
    if (d) {
        if (!json_is_object(d))
            return ema_fail(err, EMA_EFORMAT, "damping: expected an object");
        const char *model;
        if ((st = ema_json_get_string(d, "damping", "model", &model, err)))
            return st;
        int found = 0;
        for (int i = 0; i < 3; i++)
            if (strcmp(model, damping_names[i]) == 0) {
                p->damping = (ema_tire_damping)i;
                found = 1;
            }
        if (!found)
            return ema_fail(err, EMA_EFORMAT,
                            "damping.model: \"%s\": expected \"rayleigh\", \"stiffness\" or "
                            "\"modal\"", model);
        if ((st = ema_json_opt_number(d, "damping", "alpha_per_s", &p->alpha_per_s, NULL, err)) ||
            (st = ema_json_opt_number(d, "damping", "beta_s", &p->beta_s, NULL, err)) ||
            (st = ema_json_opt_number(d, "damping", "zeta0", &p->zeta0, NULL, err)) ||
            (st = read_table(d, "zeta_same", p->zeta_same, err)) ||
            (st = read_table(d, "zeta_opposite", p->zeta_opposite, err)))
            return st;
    }
    if ((st = model_json_read(root, p, err)))
        return st;
    return effect_json_read(root, p, err);
}

ema_status ema_tire_params_read(const char *path, ema_tire_params *p, ema_error *err)
{
    json_t *root;
    ema_status st = ema_json_load(path, &root, err);
    if (st)
        return st;
    ema_tire_params q;
    ema_tire_params_default(&q);
    q.alpha_per_s = 0.0;   /* a file without damping is undamped */
    q.beta_s = 0.0;
    q.zeta0 = 0.0;
    st = parse(root, &q, err);
    json_decref(root);
    if (st == EMA_OK)
        st = ema_tire_params_check(&q, err);
    if (st) {
        ema_error_prefix(err, "%s", path);
        return st;
    }
    *p = q;
    return EMA_OK;
}

static json_t *table_json(const double *tab)
{
    int last = -1;
    for (int n = 0; n <= EMA_TIRE_MAX_N; n++)
        if (tab[n] >= 0)
            last = n;
    if (last < 0)
        return NULL;
    json_t *a = json_array();
    for (int n = 0; n <= last && a; n++)
        if (json_array_append_new(a, tab[n] >= 0 ? json_real(tab[n]) : json_null())) {
            json_decref(a);
            a = NULL;
        }
    return a;
}

static int set_new(json_t *obj, const char *key, json_t *v)
{
    return v ? json_object_set_new(obj, key, v) : -1;
}

ema_status ema_tire_params_write(const char *path, const ema_tire_params *p, ema_error *err)
{
    ema_status st = ema_tire_params_check(p, err);
    if (st)
        return st;
    json_t *root = json_object(), *g = json_object(), *d = json_object();
    int bad = !root || !g || !d;
    if (!bad) {
        bad |= set_new(root, "format", json_string("ema-tire-1"));
        bad |= set_new(g, "outer_diameter_m", json_real(p->outer_diameter_m));
        bad |= set_new(g, "section_width_m", json_real(p->section_width_m));
        bad |= set_new(g, "belt_radius_m", json_real(p->belt_radius_m));
        bad |= set_new(g, "pressure_pa", json_real(p->pressure_pa));
        bad |= json_object_set(root, "geometry", g);
        bad |= set_new(root, "tread_mass_kg_per_m", json_real(p->tread_mass_kg_per_m));
        bad |= set_new(root, "bending_stiffness_n_m2", json_real(p->bending_stiffness_n_m2));
        bad |= set_new(root, "tension_n", json_real(p->tension_n));
        bad |= set_new(root, "k1_n_per_m2", json_real(p->k1_n_per_m2));
        bad |= set_new(root, "sidewall_mass_kg_per_m", json_real(p->sidewall_mass_kg_per_m));
        bad |= set_new(root, "k2_n_per_m2", json_real(p->k2_n_per_m2));
        bad |= set_new(d, "model", json_string(damping_names[p->damping]));
        bad |= set_new(d, "alpha_per_s", json_real(p->alpha_per_s));
        bad |= set_new(d, "beta_s", json_real(p->beta_s));
        bad |= set_new(d, "zeta0", json_real(p->zeta0));
        json_t *ts = table_json(p->zeta_same), *to = table_json(p->zeta_opposite);
        if (ts)
            bad |= set_new(d, "zeta_same", ts);
        if (to)
            bad |= set_new(d, "zeta_opposite", to);
        bad |= json_object_set(root, "damping", d);
        int oom;
        json_t *eff = effect_json(p, &oom);
        bad |= oom;
        if (eff)
            bad |= set_new(root, "effect", eff);
        if (p->has_model) {
            json_t *mo = json_object();
            bad |= !mo || set_new(mo, "solver", json_string(ema_tire_solver_name(p->model_solver)));
            if (mo && p->model_solver != EMA_TIRE_SOLVER_CONTINUOUS)
                bad |= set_new(mo, "n_segments", json_integer(p->model_segments));
            if (mo)
                bad |= set_new(root, "model", mo);
        }
    }
    json_decref(g);
    json_decref(d);
    if (bad) {
        json_decref(root);
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory building the JSON", path);
    }
    st = ema_json_write(path, root, err);
    json_decref(root);
    return st;
}
