/* The in-plane rigid-elastic-coupled tire model: parameters, the ema-tire-1 file and the
 * closed-form modes of the continuous model (docs/tire-model.md). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "ema/tire.h"
#include "internal.h"
#include "json_util.h"
#include "tire_effects_private.h"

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
    return ema_tire_effect_check(p, err);
}


/* Eigenvalues l[0] <= l[1] (rad^2/s^2) of [k11, -k1; -k1, k1 + k2] - l diag(m_t, m_s).
 * The product of the roots is det K / (m_t m_s): the lower root comes from it, free of the
 * cancellation of the quadratic formula. */
static void roots_2x2(double k11, double k1, double k22, double mt, double ms, double l[2])
{
    double a = k11 / mt, d = k22 / ms;
    double c2 = k1 * k1 / (mt * ms);
    double half_sum = 0.5 * (a + d);
    double disc = sqrt(0.25 * (a - d) * (a - d) + c2);
    l[1] = half_sum + disc;
    double det = a * d - c2;
    l[0] = l[1] > 0 ? det / l[1] : 0.0;
}

ema_status ema_tire_continuous(const ema_tire_params *p, int n, double f_hz[2], double ratio[2],
                               ema_error *err)
{
    ema_status st = ema_tire_params_check(p, err);
    if (st != EMA_OK)
        return st;
    if (n < 0)
        return ema_fail(err, EMA_EINVAL, "wavenumber n = %d: expected >= 0", n);
    double kappa = (double)n / p->belt_radius_m;
    double k2 = kappa * kappa;
    double k11 = p->bending_stiffness_n_m2 * k2 * k2 + p->tension_n * k2 + p->k1_n_per_m2;
    double k22 = p->k1_n_per_m2 + p->k2_n_per_m2;
    double l[2];
    roots_2x2(k11, p->k1_n_per_m2, k22, p->tread_mass_kg_per_m, p->sidewall_mass_kg_per_m, l);
    for (int i = 0; i < 2; i++) {
        f_hz[i] = sqrt(fmax(l[i], 0.0)) / (2.0 * M_PI);
        if (ratio)
            ratio[i] = p->k1_n_per_m2 / (k22 - l[i] * p->sidewall_mass_kg_per_m);
    }
    return EMA_OK;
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
    return ema_tire_effect_json_read(root, p, err);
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
        json_t *eff = ema_tire_effect_json(p, &oom);
        bad |= oom;
        if (eff)
            bad |= set_new(root, "effect", eff);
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
