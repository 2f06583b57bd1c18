/* Tests of the model extensions and of the diagnosis: the per-harmonic reduction against the
 * independently assembled dense model, closed-form limits, the first-order splitting against
 * the dense model, the ema-tire-1 effect object; then tables made by the dense model in the
 * continuous limit with one hidden effect (and noise, several seeds) must be diagnosed as that
 * effect with its parameters within 3 standard errors, a table without effect must keep the
 * baseline, the scale is m_t, and the paper's table gives the headline of README.md. */
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "ema.h"
#include "ema_test.h"

static void p_default(ema_tire_params *p)
{
    ema_tire_params_default(p);
}

/* every symmetric effect: DFT path = dense path, frequencies and shapes */
static void test_dft_equals_dense(void **state)
{
    (void)state;
    for (int e = 0; e < EMA_TIRE_EFFECT_COUNT; e++) {
        if (!ema_tire_effect_symmetric((ema_tire_effect)e))
            continue;
        ema_tire_params p;
        p_default(&p);
        p.effect = (ema_tire_effect)e;
        ema_mode_set *a, *b;
        assert_int_equal(ema_tire_effect_modes(&p, 26, EMA_TIRE_SOLVER_DFT, 6, &a, NULL), EMA_OK);
        assert_int_equal(ema_tire_effect_modes(&p, 26, EMA_TIRE_SOLVER_DENSE, 6, &b, NULL),
                         EMA_OK);
        assert_int_equal(a->n_modes, b->n_modes);
        assert_int_equal(a->n_dof, b->n_dof);
        for (size_t j = 0; j < a->n_modes; j++) {
            assert_close(a->modes[j].frequency_hz, b->modes[j].frequency_hz, 1e-9, 0);
            assert_int_equal(a->modes[j].n, b->modes[j].n);
            /* shapes of non-degenerate modes agree to sign; compare |phi| sums */
            double sa = 0, sb = 0;
            for (size_t i = 0; i < a->n_dof; i++) {
                sa += creal(a->modes[j].shape[i]) * creal(a->modes[j].shape[i]);
                sb += creal(b->modes[j].shape[i]) * creal(b->modes[j].shape[i]);
            }
            assert_close(sa, sb, 1e-6, 1e-12);
        }
        ema_mode_set_free(a);
        ema_mode_set_free(b);
    }
}

/* the baseline through the extension code = the paper's closed form; sidewall shear = the 2x2
 * with k1 + k2 + G_s kappa^2 in closed form; the rim ring with an infinitely stiff hub = the
 * fixed rim */
static void test_closed_forms(void **state)
{
    (void)state;
    ema_tire_params p;
    p_default(&p);
    for (int n = 0; n <= 10; n++) {
        double fc[2], fs[2], f[2];
        assert_int_equal(ema_tire_effect_harmonic(&p, 0, n, fc, fs, NULL), EMA_OK);
        assert_int_equal(ema_tire_continuous(&p, n, f, NULL, NULL), EMA_OK);
        assert_close(fc[0], f[0], 1e-10, 0);
        assert_close(fc[1], f[1], 1e-10, 0);
        assert_close(fs[1], f[1], 1e-10, 0);
    }
    ema_tire_params q = p;
    q.effect = EMA_TIRE_EFFECT_SIDEWALL_SHEAR;
    q.sidewall_shear_n = 3.3e4;
    for (int n = 1; n <= 10; n++) {
        double kap2 = (double)n * n / (p.belt_radius_m * p.belt_radius_m);
        double a = (p.bending_stiffness_n_m2 * kap2 * kap2 + p.tension_n * kap2 + p.k1_n_per_m2) /
                   p.tread_mass_kg_per_m;
        double d = (p.k1_n_per_m2 + p.k2_n_per_m2 + q.sidewall_shear_n * kap2) /
                   p.sidewall_mass_kg_per_m;
        double c2 = p.k1_n_per_m2 * p.k1_n_per_m2 / (p.tread_mass_kg_per_m *
                                                     p.sidewall_mass_kg_per_m);
        double l1 = 0.5 * (a + d) - sqrt(0.25 * (a - d) * (a - d) + c2);
        double l2 = 0.5 * (a + d) + sqrt(0.25 * (a - d) * (a - d) + c2);
        double fc[2], fs[2];
        assert_int_equal(ema_tire_effect_harmonic(&q, 0, n, fc, fs, NULL), EMA_OK);
        assert_close(fc[0], sqrt(l1) / (2 * M_PI), 1e-9, 0);
        assert_close(fc[1], sqrt(l2) / (2 * M_PI), 1e-9, 0);
    }
    ema_tire_params r = p;
    r.effect = EMA_TIRE_EFFECT_RIM_FLEXIBILITY;
    r.hub_stiffness_n_per_m = 1e15;
    double fc[2], fs[2], f[2];
    assert_int_equal(ema_tire_effect_harmonic(&r, 0, 1, fc, fs, NULL), EMA_OK);
    assert_int_equal(ema_tire_continuous(&p, 1, f, NULL, NULL), EMA_OK);
    assert_close(fc[0], f[0], 1e-6, 0);
    assert_close(fc[1], f[1], 1e-6, 0);
    /* Timoshenko with a very stiff shear and no rotary inertia -> Euler */
    ema_tire_params t = p;
    t.effect = EMA_TIRE_EFFECT_TREAD_ROTARY_INERTIA;
    t.tread_shear_stiffness_n = 1e13;
    t.tread_gyration_radius_m = 1e-6;
    assert_int_equal(ema_tire_effect_harmonic(&t, 0, 8, fc, fs, NULL), EMA_OK);
    assert_int_equal(ema_tire_continuous(&p, 8, f, NULL, NULL), EMA_OK);
    assert_close(fc[0], f[0], 1e-6, 0);
    assert_close(fc[1], f[1], 1e-6, 0);
}

/* the first-order splitting used by the fit against the exact dense model */
static void test_split_first_order(void **state)
{
    (void)state;
    const int N = 120;
    for (int which = 0; which < 2; which++) {
        ema_tire_params p;
        p_default(&p);
        p.effect = which ? EMA_TIRE_EFFECT_SENSOR_MASS : EMA_TIRE_EFFECT_NONUNIFORMITY;
        p.sensor_mass_kg = 0.4;
        p.nonuniformity_amplitude = 0.08;
        ema_mode_set *ms;
        assert_int_equal(ema_tire_effect_modes(&p, N, EMA_TIRE_SOLVER_DFT, 8, &ms, NULL), EMA_OK);
        ema_tire_params b = p;
        b.effect = EMA_TIRE_EFFECT_NONE;
        /* same-direction n = 1: split (exact) against first order; relative shifts */
        double lo = INFINITY, hi = 0;
        for (size_t j = 0; j < ms->n_modes; j++)
            if (ms->modes[j].n == 1 && strcmp(ms->modes[j].family, "same-direction") == 0) {
                lo = fmin(lo, ms->modes[j].frequency_hz);
                hi = fmax(hi, ms->modes[j].frequency_hz);
            }
        double fc[2], fs[2], f0[2], g0[2];
        assert_int_equal(ema_tire_effect_harmonic(&p, N, 1, fc, fs, NULL), EMA_OK);
        assert_int_equal(ema_tire_effect_harmonic(&b, N, 1, f0, g0, NULL), EMA_OK);
        double split_exact = (hi - lo) / f0[0], split_model = fabs(fs[0] - fc[0]) / f0[0];
        print_message("# %s: n = 1 split %.4f (dense), %.4f (first order)\n",
                      ema_tire_effect_name(p.effect), split_exact, split_model);
        assert_true(split_exact > 0.003);
        assert_close(split_model, split_exact, 0.10, 0);
        ema_mode_set_free(ms);
    }
}

static void test_file_round_trip(void **state)
{
    (void)state;
    char dir[512], path[600];
    ema_test_tmpdir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/eff.json", dir);
    ema_tire_params p, q;
    p_default(&p);
    p.effect = EMA_TIRE_EFFECT_TREAD_ROTARY_INERTIA;
    p.tread_shear_stiffness_n = 7.25e4;
    assert_int_equal(ema_tire_params_write(path, &p, NULL), EMA_OK);
    assert_int_equal(ema_tire_params_read(path, &q, NULL), EMA_OK);
    assert_int_equal(q.effect, EMA_TIRE_EFFECT_TREAD_ROTARY_INERTIA);
    assert_close(q.tread_shear_stiffness_n, 7.25e4, 1e-14, 0);
    /* a file without an effect object is the paper's model */
    FILE *fp = fopen(path, "w");
    fprintf(fp, "{\"format\": \"ema-tire-1\", \"geometry\": {\"outer_diameter_m\": 1.32, "
                "\"section_width_m\": 0.438, \"belt_radius_m\": 0.63, \"pressure_pa\": 790000},"
                " \"tread_mass_kg_per_m\": 20, \"bending_stiffness_n_m2\": 170, \"tension_n\": "
                "164000, \"k1_n_per_m2\": 5.8e6, \"sidewall_mass_kg_per_m\": 8, \"k2_n_per_m2\": "
                "4e6}\n");
    fclose(fp);
    assert_int_equal(ema_tire_params_read(path, &q, NULL), EMA_OK);
    assert_int_equal(q.effect, EMA_TIRE_EFFECT_NONE);
    /* a bad effect is refused with the key named */
    fp = fopen(path, "w");
    fprintf(fp, "{\"format\": \"ema-tire-1\", \"geometry\": {\"outer_diameter_m\": 1.32, "
                "\"section_width_m\": 0.438, \"belt_radius_m\": 0.63, \"pressure_pa\": 790000},"
                " \"tread_mass_kg_per_m\": 20, \"bending_stiffness_n_m2\": 170, \"tension_n\": "
                "164000, \"k1_n_per_m2\": 5.8e6, \"sidewall_mass_kg_per_m\": 8, \"k2_n_per_m2\": "
                "4e6, \"effect\": {\"name\": \"rim-flexibility\", \"rim_mass_kg\": -1}}\n");
    fclose(fp);
    ema_error err;
    assert_int_equal(ema_tire_params_read(path, &q, &err), EMA_EINVAL);
    assert_non_null(strstr(ema_error_detail(&err), "rim_mass_kg"));
    remove(path);
}

/* ---- hidden effects ----
 *
 * Tables: same-direction n = 0..12 and opposite-direction n = 0..10 below 320 Hz (about what a
 * per-wavenumber identification gives), made by models the diagnosis does not fit: the dense finite-difference
 * assembly (ema_tire_effect_assemble, solved by LAPACK) at N = 96 and 192, extrapolated to the
 * continuous limit (f = (4 f_192 - f_96) / 3: the FD error is O(1/N^2)); the diagnosis fits the
 * continuous model through its per-harmonic code. The truth's sidewall mass is not the start's
 * (m_s / m_t = 0.75 against 0.40), nor are its stiffnesses; m_s is identified, m_t is the scale.
 * Frequencies get 0.1 % Gaussian noise (the default uncertainty of a mode): each case runs at
 * several seeds, and each must be named at every seed with its parameter within 3 standard
 * errors (a tolerance from the noise, not from one run). */

enum { NSEG = 96 };

/* the truth of every case: masses and stiffnesses away from the diagnosis' start */
static void truth_params(ema_tire_params *t)
{
    ema_tire_params_default(t);
    t->sidewall_mass_kg_per_m = 15.1;
    t->bending_stiffness_n_m2 = 61.0;
    t->tension_n = 1.71e5;
    t->k1_n_per_m2 = 8.4e6;
    t->k2_n_per_m2 = 4.6e6;
}

/* family, n, rank (0 = lower) of a dense mode set's modes: the member the sensor at 0 degrees
 * sees most (largest tread amplitude there) or, with pairs, both members in frequency order */
typedef struct {
    int fam, n, rank;
    double f_hz, angle_deg;
} tmode;

static size_t dense_table(const ema_tire_params *p, int N, int pairs, int opp_min, tmode *out,
                          size_t cap)
{
    ema_mode_set *ms;
    assert_int_equal(ema_tire_effect_modes(p, N, EMA_TIRE_SOLVER_DENSE, 20, &ms, NULL), EMA_OK);
    ema_tire_measured *cl;
    assert_int_equal(ema_tire_measured_from_modes(ms, &cl, NULL), EMA_OK);
    size_t k = 0;
    for (int fam = 0; fam < 2; fam++)
        for (int n = fam ? opp_min : 0; n <= (fam ? 10 : 12); n++) {
            const char *fname = fam ? "opposite-direction" : "same-direction";
            int best[2] = {-1, -1};
            double amp[2] = {-INFINITY, -INFINITY};
            for (size_t j = 0; j < ms->n_modes; j++) {
                const ema_mode *md = &ms->modes[j];
                if (md->n != n || strcmp(md->family, fname) != 0 || md->frequency_hz > 320.0)
                    continue; /* the band of a hammer test */
                /* the family's mode is the one whose kinetic energy is most in the radial
                 * motion of tread and sidewall (not in the sidewall chain's internal motion,
                 * the Timoshenko rotation, the tangential motion or the rim) */
                double ds = 2.0 * M_PI * p->belt_radius_m / N, ms = p->sidewall_mass_kg_per_m;
                if (p->effect == EMA_TIRE_EFFECT_SIDEWALL_DISTRIBUTED_MASS)
                    ms = p->sidewall_mass_spread * ms / p->sidewall_chain_masses +
                         (1.0 - p->sidewall_mass_spread) * ms;
                double a = 0.0;
                for (int i = 0; i < N; i++)
                    a += ds * (p->tread_mass_kg_per_m * creal(md->shape[i]) * creal(md->shape[i]) +
                               ms * creal(md->shape[N + i]) * creal(md->shape[N + i]));
                if (a > amp[0]) {
                    amp[1] = amp[0], best[1] = best[0];
                    amp[0] = a, best[0] = (int)j;
                } else if (a > amp[1]) {
                    amp[1] = a, best[1] = (int)j;
                }
            }
            int nq = pairs && n > 0 ? 2 : 1;
            if (best[0] < 0)
                continue; /* above the band */
            /* of a doublet (two modes of share near 1) the member the sensor at 0 degrees sees */
            if (nq == 1 && n > 0 && best[1] >= 0 && amp[1] > 0.8 * amp[0] &&
                fabs(creal(ms->modes[best[1]].shape[0])) > fabs(creal(ms->modes[best[0]].shape[0])))
                best[0] = best[1];
            if (nq == 2 && ms->modes[best[0]].frequency_hz > ms->modes[best[1]].frequency_hz) {
                int t = best[0];
                best[0] = best[1], best[1] = t;
            }
            for (int q = 0; q < nq; q++) {
                assert_true(best[q] >= 0);
                double angle = NAN;
                for (size_t i = 0; i < cl->n_modes; i++)
                    if (cl->modes[i].order == ms->modes[best[q]].index)
                        angle = cl->modes[i].pattern_angle_deg;
                assert_true(k < cap);
                out[k++] = (tmode){fam, n, q, ms->modes[best[q]].frequency_hz, angle};
            }
        }
    ema_tire_measured_free(cl);
    ema_mode_set_free(ms);
    return k;
}

/* The continuous-limit table of p (Richardson over N = 96, 192), noise-free; m->modes get the
 * pattern angles of the N = 192 shapes. */
static ema_tire_measured *truth_table(const ema_tire_params *p, int pairs, int opp_min)
{
    tmode a[96], b[96];
    size_t na = dense_table(p, NSEG, pairs, opp_min, a, 96);
    size_t nb = dense_table(p, 2 * NSEG, pairs, opp_min, b, 96);
    assert_int_equal(na, nb);
    ema_tire_measured *m;
    assert_int_equal(ema_tire_measured_alloc(&m, na, NULL), EMA_OK);
    for (size_t k = 0; k < na; k++) {
        assert_int_equal(a[k].n, b[k].n);
        ema_tire_measured_mode *mm = &m->modes[k];
        mm->order = (int)k + 1;
        mm->family = b[k].fam ? EMA_TIRE_FAMILY_OPPOSITE : EMA_TIRE_FAMILY_SAME;
        mm->n = b[k].n;
        mm->frequency_hz = (4.0 * b[k].f_hz - a[k].f_hz) / 3.0;
        mm->pattern_angle_deg = b[k].angle_deg;
    }
    return m;
}

static ema_tire_measured *with_noise(const ema_tire_measured *t, double noise, uint64_t seed)
{
    ema_tire_measured *m;
    assert_int_equal(ema_tire_measured_alloc(&m, t->n_modes, NULL), EMA_OK);
    uint64_t rs = seed * 0x9E3779B97F4A7C15ULL + 17;
    for (size_t k = 0; k < t->n_modes; k++) {
        m->modes[k] = t->modes[k];
        m->modes[k].frequency_hz *= 1.0 + noise * ema_test_randn(&rs);
    }
    return m;
}

typedef struct {
    ema_tire_effect effect;
    double value;   /* hidden strength */
    int pairs;      /* table lists both doublet members */
    int opp_min;    /* first opposite-direction n in the table */
    int n_seeds;
} hidden_case;

static const ema_diagnose_candidate *find(const ema_diagnose_result *r, ema_tire_effect e)
{
    for (size_t k = 0; k < r->n_candidates; k++)
        if (r->cand[k].effect == e)
            return &r->cand[k];
    return NULL;
}

/* z-score of the identified parameter id of cd against its truth (0 for a value held at the end
 * of its own range that is the truth: mu = 1) */
static double zscore(const ema_diagnose_candidate *cd, int id, double truth)
{
    for (int j = 0; j < cd->n_free; j++)
        if (cd->free_id[j] == id) {
            if (cd->at_bound[j] && !cd->effect_at_bound && id == EMA_DIAGNOSE_PARAM_EFFECT)
                return fabs(cd->value[j] - truth) <= 1e-6 * truth ? 0.0 : INFINITY;
            return (cd->value[j] - truth) / cd->std_error[j];
        }
    return NAN;
}

static void run_case(const hidden_case *hc, ema_tire_params *truth_out)
{
    ema_tire_params truth;
    truth_params(&truth);
    truth.effect = hc->effect;
    if (hc->effect == EMA_TIRE_EFFECT_SIDEWALL_DISTRIBUTED_MASS)
        truth.sidewall_mass_kg_per_m = 25.0; /* heavy: the lumped mass cannot stand in for it */
    if (hc->effect == EMA_TIRE_EFFECT_NONUNIFORMITY)
        truth.nonuniformity_angle_deg = 20.0;
    if (hc->effect != EMA_TIRE_EFFECT_NONE)
        ema_tire_effect_param_set(&truth, hc->value);
    if (truth_out)
        *truth_out = truth;
    ema_tire_measured *t = truth_table(&truth, hc->pairs, hc->opp_min);
    ema_diagnose_config cfg;
    ema_diagnose_config_default(&cfg);
    cfg.procedure_n_max = -1; /* not the subject here */
    cfg.start.sidewall_chain_masses = truth.sidewall_chain_masses; /* the candidate's form */
    int named = 0, within = 0;
    for (int s = 0; s < hc->n_seeds; s++) {
        ema_tire_measured *m = with_noise(t, 1e-3, (uint64_t)(s + 1) * 31 + hc->effect);
        ema_diagnose_result *r;
        ema_error err;
        ema_status st = ema_diagnose_run(m, NULL, &cfg, &r, &err);
        if (st)
            print_error("%s\n", ema_error_detail(&err));
        assert_int_equal(st, EMA_OK);
        const ema_diagnose_candidate *b = &r->cand[r->best];
        const ema_diagnose_candidate *h = find(r, hc->effect);
        double z = NAN, zm = zscore(h, EMA_TIRE_FIT_MS, truth.sidewall_mass_kg_per_m);
        if (hc->effect != EMA_TIRE_EFFECT_NONE)
            z = zscore(h, EMA_DIAGNOSE_PARAM_EFFECT, hc->value);
        print_message("# hidden %s, seed %d: named %s; %s z = %+.2f, m_s %.3f (z = %+.2f), rms "
                      "%.3f -> %.3f %%, dAICc %.1f, CV %.3f -> %.3f %%, shift %.1f sigma\n",
                      ema_tire_effect_name(hc->effect), s + 1, ema_tire_effect_name(b->effect),
                      hc->effect ? ema_tire_effect_param(hc->effect)->symbol : "-", z,
                      h->params.sidewall_mass_kg_per_m, zm, r->cand[0].rms_error_pct,
                      h->rms_error_pct, h->aicc - r->cand[0].aicc, r->cand[0].cv_rms_error_pct,
                      h->cv_rms_error_pct, h->max_shift_sigma);
        named += b->effect == hc->effect;
        within += (hc->effect == EMA_TIRE_EFFECT_NONE || fabs(z) <= 3.0) && fabs(zm) <= 3.0;
        if (hc->effect == EMA_TIRE_EFFECT_NONUNIFORMITY && b->effect == hc->effect) {
            /* the variation's order and angle from the most split doublet */
            print_message("#   split n = %d (%.2f %%), angle %.2f deg\n", r->split_n, r->split_pct,
                          b->params.nonuniformity_angle_deg);
            assert_int_equal(b->params.nonuniformity_order, 2);
            assert_close(b->params.nonuniformity_angle_deg, 20.0, 0, 1.0);
        }
        ema_diagnose_result_free(r);
        ema_tire_measured_free(m);
    }
    ema_tire_measured_free(t);
    print_message("# hidden %s: named at %d of %d seeds, parameters within 3 standard errors at "
                  "%d\n", ema_tire_effect_name(hc->effect), named, hc->n_seeds, within);
    assert_int_equal(named, hc->n_seeds);
    assert_int_equal(within, hc->n_seeds);
}

static void test_hidden_none(void **s)
{
    (void)s;
    hidden_case c = {EMA_TIRE_EFFECT_NONE, 0, 0, 0, 3};
    run_case(&c, NULL);
}
static void test_hidden_distributed(void **s)
{
    (void)s;
    hidden_case c = {EMA_TIRE_EFFECT_SIDEWALL_DISTRIBUTED_MASS, 1.0, 0, 0, 2};
    run_case(&c, NULL);
}
static void test_hidden_shear(void **s)
{
    (void)s;
    hidden_case c = {EMA_TIRE_EFFECT_SIDEWALL_SHEAR, 4e4, 0, 0, 2};
    run_case(&c, NULL);
}
static void test_hidden_rim(void **s)
{
    (void)s;
    hidden_case c = {EMA_TIRE_EFFECT_RIM_FLEXIBILITY, 3e7, 0, 0, 2};
    run_case(&c, NULL);
}
static void test_hidden_rotary(void **s)
{
    (void)s;
    hidden_case c = {EMA_TIRE_EFFECT_TREAD_ROTARY_INERTIA, 4e3, 0, 0, 3};
    run_case(&c, NULL);
}
static void test_hidden_tangential(void **s)
{
    (void)s;
    hidden_case c = {EMA_TIRE_EFFECT_TANGENTIAL, 2e6, 0, 0, 2};
    run_case(&c, NULL);
}
static void test_hidden_nonuniformity(void **s)
{
    (void)s;
    hidden_case c = {EMA_TIRE_EFFECT_NONUNIFORMITY, 0.1, 1, 4, 2};
    run_case(&c, NULL);
}
static void test_hidden_sensor(void **s)
{
    (void)s;
    hidden_case c = {EMA_TIRE_EFFECT_SENSOR_MASS, 0.5, 1, 4, 2};
    run_case(&c, NULL);
}

/* The decision's third rule: a candidate is named only when it moves some predicted frequency
 * by more than matter_sigma times that mode's uncertainty. max_shift_sigma is checked against
 * the predictions and uncertainties the result reports; set above it, the baseline is kept. */
static void test_matter_rule(void **state)
{
    (void)state;
    char path[1024];
    ema_tire_measured *m;
    assert_int_equal(ema_tire_measured_read(
                         ema_test_data(path, sizeof path, "tire/gl073a-measured-modes.csv"), &m,
                         NULL),
                     EMA_OK);
    ema_diagnose_config cfg;
    ema_diagnose_config_default(&cfg);
    cfg.effects = 1u << EMA_TIRE_EFFECT_SIDEWALL_SHEAR;
    cfg.procedure_n_max = -1;
    ema_diagnose_result *r;
    assert_int_equal(ema_diagnose_run(m, NULL, &cfg, &r, NULL), EMA_OK);
    assert_int_equal(r->best, 1);
    double shift = 0.0;
    for (size_t i = 0; i < r->n_modes; i++)
        shift = fmax(shift, fabs(r->cand[1].predicted_hz[i] - r->cand[0].predicted_hz[i]) /
                                (1e-2 * r->uncertainty_pct[i] * r->modes[i].frequency_hz));
    assert_close(r->cand[1].max_shift_sigma, shift, 1e-9, 0);
    ema_diagnose_result_free(r);
    cfg.matter_sigma = 1.05 * shift;
    assert_int_equal(ema_diagnose_run(m, NULL, &cfg, &r, NULL), EMA_OK);
    assert_int_equal(r->best, 0);
    assert_false(r->cand[1].matters);
    ema_diagnose_result_free(r);
    cfg.matter_sigma = 0.95 * shift;
    assert_int_equal(ema_diagnose_run(m, NULL, &cfg, &r, NULL), EMA_OK);
    assert_int_equal(r->best, 1);
    ema_diagnose_result_free(r);
    ema_tire_measured_free(m);
}

/* Aliasing: on 34 tread points the same-direction modes crowding below the sidewall resonance
 * (n = 12..34 of a tire without circumferential sidewall coupling) are identified as blends,
 * biased by 0.1-0.3 %; the diagnosis raises their uncertainty from the model's aliases within
 * their bandwidth and keeps the baseline. The table: the continuous closed form (the test's own
 * 2 x 2), 3 % damping, 0.01 % noise, and the bias of an identification at 45 dB on such a tire
 * (tests/cli/cli-diagnose.sh: +0.24 % at n = 16, +0.1..0.3 % at the folded n = 23..30). */
static void test_aliasing(void **state)
{
    (void)state;
    ema_tire_params t;
    truth_params(&t);
    ema_tire_measured *m;
    assert_int_equal(ema_tire_measured_alloc(&m, 64, NULL), EMA_OK);
    size_t k = 0;
    uint64_t rs = 0x5a17;
    for (int fam = 0; fam < 2; fam++)
        for (int n = 0; n <= (fam ? 10 : 30); n++) {
            double kap2 = (double)n * n / (t.belt_radius_m * t.belt_radius_m);
            double a = (t.bending_stiffness_n_m2 * kap2 * kap2 + t.tension_n * kap2 +
                        t.k1_n_per_m2) / t.tread_mass_kg_per_m;
            double d = (t.k1_n_per_m2 + t.k2_n_per_m2) / t.sidewall_mass_kg_per_m;
            double c2 = t.k1_n_per_m2 * t.k1_n_per_m2 /
                        (t.tread_mass_kg_per_m * t.sidewall_mass_kg_per_m);
            double l = 0.5 * (a + d) + (fam ? 1 : -1) * sqrt(0.25 * (a - d) * (a - d) + c2);
            double bias = 0.0;
            if (!fam && n >= 13 && n <= 17)
                bias = 1e-3 * (n - 12) * 0.6; /* +0.06 .. +0.30 % */
            if (!fam && n >= 23)
                bias = 2e-3;
            ema_tire_measured_mode *mm = &m->modes[k++];
            mm->family = fam ? EMA_TIRE_FAMILY_OPPOSITE : EMA_TIRE_FAMILY_SAME;
            mm->n = n;
            mm->frequency_hz = sqrt(l) / (2.0 * M_PI) * (1.0 + bias + 1e-4 * ema_test_randn(&rs));
            mm->damping_ratio = 0.03;
            mm->n_tread_points = 34;
            mm->band_hz[0] = 20.0;
            mm->band_hz[1] = 320.0;
        }
    m->n_modes = k;
    ema_diagnose_config cfg;
    ema_diagnose_config_default(&cfg);
    cfg.procedure_n_max = -1;
    ema_diagnose_result *r;
    assert_int_equal(ema_diagnose_run(m, NULL, &cfg, &r, NULL), EMA_OK);
    size_t n_alias = 0;
    for (size_t i = 0; i < r->n_modes; i++) {
        /* the rule, from the test's truth: an alias of the same pattern within the bandwidth */
        const ema_tire_measured_mode *mm = &r->modes[i];
        n_alias += r->uncertainty_source[i] == 2;
        if (mm->family == EMA_TIRE_FAMILY_SAME && mm->n <= 8)
            assert_int_not_equal(r->uncertainty_source[i], 2);
        if (mm->family == EMA_TIRE_FAMILY_SAME && mm->n >= 14 && mm->n <= 20)
            assert_int_equal(r->uncertainty_source[i], 2);
    }
    print_message("# aliasing: %zu modes raised; best %s (shear dAICc %+.1f, shift %.2f sigma)\n",
                  n_alias, ema_tire_effect_name(r->cand[r->best].effect),
                  find(r, EMA_TIRE_EFFECT_SIDEWALL_SHEAR)->aicc - r->cand[0].aicc,
                  find(r, EMA_TIRE_EFFECT_SIDEWALL_SHEAR)->max_shift_sigma);
    assert_int_equal(r->best, 0);
    ema_diagnose_result_free(r);
    ema_tire_measured_free(m);
}

/* The scale: a truth with another tread mass (23 kg/m against the start's 20.15) is identified
 * in the start's scale, every stiffness and mass times 20.15 / 23; the ratios come back. */
static void test_scale(void **state)
{
    (void)state;
    ema_tire_params t;
    truth_params(&t);
    t.tread_mass_kg_per_m = 23.0;
    t.effect = EMA_TIRE_EFFECT_SIDEWALL_SHEAR;
    t.sidewall_shear_n = 4e4;
    ema_tire_measured *m;
    assert_int_equal(ema_tire_measured_alloc(&m, 18, NULL), EMA_OK);
    size_t k = 0;
    for (int fam = 0; fam < 2; fam++)
        for (int n = 1; n <= (fam ? 10 : 8); n++) {
            /* the shear-coupled 2 x 2 problem in closed form (test_closed_forms) */
            double kap2 = (double)n * n / (t.belt_radius_m * t.belt_radius_m);
            double a = (t.bending_stiffness_n_m2 * kap2 * kap2 + t.tension_n * kap2 +
                        t.k1_n_per_m2) / t.tread_mass_kg_per_m;
            double d = (t.k1_n_per_m2 + t.k2_n_per_m2 + t.sidewall_shear_n * kap2) /
                       t.sidewall_mass_kg_per_m;
            double c2 = t.k1_n_per_m2 * t.k1_n_per_m2 /
                        (t.tread_mass_kg_per_m * t.sidewall_mass_kg_per_m);
            double l = 0.5 * (a + d) + (fam ? 1 : -1) * sqrt(0.25 * (a - d) * (a - d) + c2);
            m->modes[k].family = fam ? EMA_TIRE_FAMILY_OPPOSITE : EMA_TIRE_FAMILY_SAME;
            m->modes[k].n = n;
            m->modes[k++].frequency_hz = sqrt(l) / (2.0 * M_PI);
        }
    ema_diagnose_config cfg;
    ema_diagnose_config_default(&cfg);
    cfg.effects = 1u << EMA_TIRE_EFFECT_SIDEWALL_SHEAR;
    cfg.procedure_n_max = -1;
    ema_diagnose_result *r;
    assert_int_equal(ema_diagnose_run(m, NULL, &cfg, &r, NULL), EMA_OK);
    const ema_diagnose_candidate *c = &r->cand[1];
    assert_int_equal(r->best, 1);
    double s = cfg.start.tread_mass_kg_per_m / t.tread_mass_kg_per_m;
    assert_true(c->rms_error_pct < 1e-4); /* the truth is in the family: exact */
    assert_close(c->params.sidewall_mass_kg_per_m, s * t.sidewall_mass_kg_per_m, 1e-5, 0);
    assert_close(c->params.k1_n_per_m2, s * t.k1_n_per_m2, 1e-5, 0);
    assert_close(c->params.tension_n, s * t.tension_n, 1e-5, 0);
    assert_close(c->effect_value, s * t.sidewall_shear_n, 1e-5, 0);
    ema_diagnose_result_free(r);
    ema_tire_measured_free(m);
}

/* the paper's table: the headline of README.md and docs/diagnosis.md */
static void test_paper_table(void **state)
{
    (void)state;
    char path[1024], dir[512], out[600], md[600];
    ema_tire_measured *m;
    assert_int_equal(ema_tire_measured_read(
                         ema_test_data(path, sizeof path, "tire/gl073a-measured-modes.csv"), &m,
                         NULL),
                     EMA_OK);
    ema_diagnose_config cfg;
    ema_diagnose_config_default(&cfg);
    ema_diagnose_result *r;
    assert_int_equal(ema_diagnose_run(m, NULL, &cfg, &r, NULL), EMA_OK);
    const ema_diagnose_candidate *b = &r->cand[0], *w = &r->cand[r->best];
    /* the baseline with m_s identified is the least-squares fit of the defaults
     * (docs/tire-model.md): it misses the two ends of the veering by 5.4 % */
    assert_close(b->rms_error_pct, 2.544, 0, 0.002);
    assert_close(b->max_error_pct, 5.394, 0, 0.002);
    /* the named cause and the figures of the headline */
    assert_string_equal(ema_tire_effect_name(w->effect), "sidewall-shear-coupling");
    assert_close(w->rms_error_pct, 0.368, 0, 0.002);
    assert_close(w->max_error_pct, 0.936, 0, 0.002);
    assert_true(b->rms_error_pct / w->rms_error_pct >= 6.85);
    assert_close(w->aicc - b->aicc, -64.0, 0, 0.1);
    assert_close(w->effect_value, 4.302e4, 1e-3, 0);
    /* every parameter identified, none at a bound: m_s among them, EI = 34 N m^2 */
    assert_int_equal(w->n_free, 6);
    const double want[6] = {34.12, 1.619e5, 8.531e6, 4.207e6, 13.27, 4.302e4};
    for (int j = 0; j < 6; j++) {
        assert_false(w->at_bound[j]);
        assert_true(w->std_error[j] > 0 && w->std_error[j] < 0.6 * w->value[j]);
        assert_close(w->value[j], want[j], 2e-3, 0);
    }
    assert_int_equal(w->free_id[4], EMA_TIRE_FIT_MS);
    /* the paper's procedure, extended: from n = 3..6 the baseline misses 4 modes by more than
     * 5 % (same-direction n = 1 by 12.1 %), the shear coupling 1 (opposite n = 10, 5.8 %) */
    assert_true(r->has_procedure);
    assert_int_equal(r->procedure_n_fitted, 8);
    assert_int_equal(r->procedure[0].n_outside_5pct, 4);
    assert_close(r->procedure[0].max_error_pct, 12.12, 0, 0.01);
    assert_int_equal(r->procedure[1].n_outside_5pct, 1);
    assert_close(r->procedure[1].max_error_pct, 5.81, 0, 0.01);
    ema_test_tmpdir(dir, sizeof dir);
    snprintf(out, sizeof out, "%s/d.json", dir);
    snprintf(md, sizeof md, "%s/d.md", dir);
    assert_int_equal(ema_diagnose_write_json(out, r, NULL), EMA_OK);
    assert_int_equal(ema_diagnose_write_md(md, r, NULL), EMA_OK);
    remove(out);
    remove(md);
    ema_diagnose_result_free(r);
    /* too few modes */
    m->n_modes = 5;
    ema_error err;
    assert_int_equal(ema_diagnose_run(m, NULL, &cfg, &r, &err), EMA_ENODATA);
    ema_tire_measured_free(m);
}

/* The leave-one-mode-out error against the same refit done by another code path: the
 * identification of ema/tire_fit.h (Levenberg-Marquardt from the full fit, the one mode left out
 * of the table), predicting the mode left out with the closed form. */
static void test_cross_validation(void **state)
{
    (void)state;
    char path[1024];
    ema_tire_measured *m;
    assert_int_equal(ema_tire_measured_read(
                         ema_test_data(path, sizeof path, "tire/gl073a-measured-modes.csv"), &m,
                         NULL),
                     EMA_OK);
    ema_diagnose_config cfg;
    ema_diagnose_config_default(&cfg);
    cfg.effects = 0;
    cfg.procedure_n_max = -1;
    ema_diagnose_result *r;
    assert_int_equal(ema_diagnose_run(m, NULL, &cfg, &r, NULL), EMA_OK);
    const ema_diagnose_candidate *b = &r->cand[0];
    double cv = 0.0;
    for (size_t i = 0; i < m->n_modes; i++) {
        ema_tire_measured *loo;
        assert_int_equal(ema_tire_measured_alloc(&loo, m->n_modes - 1, NULL), EMA_OK);
        for (size_t j = 0, k = 0; j < m->n_modes; j++)
            if (j != i)
                loo->modes[k++] = m->modes[j];
        ema_tire_fit_config fc = ema_tire_fit_config_default();
        fc.method = EMA_TIRE_FIT_METHOD_LM;
        fc.use_n_min = 0;
        fc.use_n_max = EMA_TIRE_MAX_N;
        fc.free_mask = EMA_TIRE_FIT_STIFFNESSES | (1u << EMA_TIRE_FIT_MS);
        ema_tire_fit_result *fr;
        assert_int_equal(ema_tire_fit_identify(loo, &b->params, &fc, &fr, NULL), EMA_OK);
        double f[2];
        assert_int_equal(ema_tire_continuous(&fr->params, m->modes[i].n, f, NULL, NULL), EMA_OK);
        double e = f[m->modes[i].family] / m->modes[i].frequency_hz - 1.0;
        cv += e * e;
        ema_tire_fit_result_free(fr);
        ema_tire_measured_free(loo);
    }
    cv = 100.0 * sqrt(cv / (double)m->n_modes);
    print_message("# leave-one-mode-out RMS: diagnosis %.4f %%, refits %.4f %% (in-sample %.4f "
                  "%%)\n", b->cv_rms_error_pct, cv, b->rms_error_pct);
    assert_close(b->cv_rms_error_pct, cv, 2e-3, 0);
    ema_diagnose_result_free(r);
    ema_tire_measured_free(m);
}

/* The decision rule on its thresholds: a candidate is named when its AICc is lower than the
 * baseline's by the margin AND its cross-validated error lower by the ratio; with either threshold
 * set just past the candidate's own figures the baseline is kept (each threshold is obeyed). */
static void test_decision_thresholds(void **state)
{
    (void)state;
    char path[1024];
    ema_tire_measured *m;
    assert_int_equal(ema_tire_measured_read(
                         ema_test_data(path, sizeof path, "tire/gl073a-measured-modes.csv"), &m,
                         NULL),
                     EMA_OK);
    ema_diagnose_config cfg;
    ema_diagnose_config_default(&cfg);
    cfg.effects = 1u << EMA_TIRE_EFFECT_SIDEWALL_SHEAR;
    ema_diagnose_result *r;
    assert_int_equal(ema_diagnose_run(m, NULL, &cfg, &r, NULL), EMA_OK);
    int k = -1;
    for (size_t c = 1; c < r->n_candidates; c++)
        if (r->cand[c].effect == EMA_TIRE_EFFECT_SIDEWALL_SHEAR && r->cand[c].ok)
            k = (int)c;
    assert_true(k > 0);
    double delta = r->cand[k].aicc - r->cand[0].aicc;
    double ratio = r->cand[0].cv_rms_error_pct / r->cand[k].cv_rms_error_pct;
    print_message("# sidewall-shear-coupling: dAICc %.2f, cross-validated error %.3g times "
                  "lower\n", delta, ratio);
    ema_diagnose_result_free(r);
    assert_true(delta < -1 && ratio > 1.05); /* room for thresholds on both sides */
    const struct {
        double margin, ratio;
        int named;
    } cases[] = {{delta + 0.5, ratio / 1.02, 1},
                 {delta - 0.5, ratio / 1.02, 0},
                 {delta + 0.5, ratio * 1.02, 0}};
    for (int c = 0; c < 3; c++) {
        cfg.aicc_margin = cases[c].margin;
        cfg.cv_ratio = cases[c].ratio;
        assert_int_equal(ema_diagnose_run(m, NULL, &cfg, &r, NULL), EMA_OK);
        if ((r->best == k) != cases[c].named)
            fail_msg("margin %.2f, ratio %.3f: best %d, expected %s", cases[c].margin,
                     cases[c].ratio, r->best, cases[c].named ? "the candidate" : "the baseline");
        ema_diagnose_result_free(r);
    }
    ema_tire_measured_free(m);
}

/* A result with the seven extensions fitted: AICc 0 for the baseline, aicc[k] for effect k. */
static ema_diagnose_result *fake_result(const double *aicc, int best, double noise_pct)
{
    ema_diagnose_result *r = calloc(1, sizeof *r);
    r->n_candidates = EMA_TIRE_EFFECT_COUNT;
    r->cand = calloc(r->n_candidates, sizeof *r->cand);
    assert_non_null(r);
    r->best = best;
    for (size_t k = 0; k < r->n_candidates; k++) {
        r->cand[k].effect = (ema_tire_effect)k;
        r->cand[k].ok = 1;
        r->cand[k].aicc = k ? aicc[k] : 0.0;
        if (k && (r->runner_up == 0 || r->cand[k].aicc < r->cand[r->runner_up].aicc))
            r->runner_up = (int)k;
    }
    r->cand[0].noise_pct = noise_pct;
    r->n_modes = 20;
    return r;
}

/* The whole-set check's rule (ema/diagnose.h): wanted when the baseline is kept and an
 * extension that breaks the axisymmetry ranks first below it, or the baseline leaves a model
 * error; the whole set's diagnosis is taken when it names such an extension. */
static void test_whole_set_check(void **state)
{
    (void)state;
    double a[EMA_TIRE_EFFECT_COUNT] = {0, 3, 2, 4, 5, 300, 1, 1};
    a[EMA_TIRE_EFFECT_SENSOR_MASS] = -5.5;
    ema_diagnose_result *r = fake_result(a, 0, 0.0);
    assert_int_equal(ema_diagnose_check_wanted(r), 1);
    a[EMA_TIRE_EFFECT_SENSOR_MASS] = 2.5; /* the shear coupling first, no model error */
    a[EMA_TIRE_EFFECT_SIDEWALL_SHEAR] = -4.0;
    ema_diagnose_result *q = fake_result(a, 0, 0.0);
    assert_int_equal(ema_diagnose_check_wanted(q), 0);
    q->cand[0].noise_pct = 0.5;
    assert_int_equal(ema_diagnose_check_wanted(q), 2);
    q->best = EMA_TIRE_EFFECT_SIDEWALL_SHEAR; /* an extension named: nothing to check */
    assert_int_equal(ema_diagnose_check_wanted(q), 0);
    ema_diagnose_result_free(q);
    /* the whole set names the sensor mass: its diagnosis is the result */
    double w[EMA_TIRE_EFFECT_COUNT] = {0, 4, 5, 6, 3, 200, -6, -30.8};
    ema_diagnose_result *ws = fake_result(w, EMA_TIRE_EFFECT_SENSOR_MASS, 0.0);
    ws->n_modes = 19;
    ema_diagnose_result *res = r;
    ema_diagnose_check_settle(&res, ws);
    assert_ptr_equal(res, ws);
    assert_true(res->check.ran && res->check.adopted);
    assert_int_equal(res->check.reason, 1);
    assert_int_equal(res->check.effect, EMA_TIRE_EFFECT_SENSOR_MASS);
    assert_int_equal(res->check.first_n_modes, 20);
    assert_int_equal(res->check.whole_set_n_modes, 19);
    assert_float_equal(res->check.first_delta_aicc, -5.5, 1e-12);
    assert_float_equal(res->check.whole_set_delta_aicc, -30.8, 1e-12);
    assert_non_null(strstr(res->evidence, "whole set"));
    ema_diagnose_result_free(res);
    /* the whole set keeps the baseline: the per-wavenumber result stands, with the record */
    a[EMA_TIRE_EFFECT_SENSOR_MASS] = -5.5;
    r = fake_result(a, 0, 0.0);
    ws = fake_result(w, 0, 0.0);
    res = r;
    ema_diagnose_check_settle(&res, ws);
    assert_ptr_equal(res, r);
    assert_true(res->check.ran && !res->check.adopted);
    assert_int_equal(res->check.whole_set_best, EMA_TIRE_EFFECT_NONE);
    ema_diagnose_result_free(res);
    /* an extension that keeps the axisymmetry named on the whole set is not taken */
    r = fake_result(a, 0, 0.0);
    ws = fake_result(w, EMA_TIRE_EFFECT_SIDEWALL_SHEAR, 0.0);
    res = r;
    ema_diagnose_check_settle(&res, ws);
    assert_ptr_equal(res, r);
    assert_false(res->check.adopted);
    ema_diagnose_result_free(res);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_dft_equals_dense),
        cmocka_unit_test(test_closed_forms),
        cmocka_unit_test(test_split_first_order),
        cmocka_unit_test(test_file_round_trip),
        cmocka_unit_test(test_hidden_none),
        cmocka_unit_test(test_hidden_distributed),
        cmocka_unit_test(test_hidden_shear),
        cmocka_unit_test(test_hidden_rim),
        cmocka_unit_test(test_hidden_rotary),
        cmocka_unit_test(test_hidden_tangential),
        cmocka_unit_test(test_hidden_nonuniformity),
        cmocka_unit_test(test_hidden_sensor),
        cmocka_unit_test(test_scale),
        cmocka_unit_test(test_matter_rule),
        cmocka_unit_test(test_aliasing),
        cmocka_unit_test(test_paper_table),
        cmocka_unit_test(test_cross_validation),
        cmocka_unit_test(test_decision_thresholds),
        cmocka_unit_test(test_whole_set_check),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
