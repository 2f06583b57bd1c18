/* Wavenumber split and identification per circumferential harmonic. Truths: the real DFT pair
 * (the split inverted exactly), FRFs of an analytic axisymmetric ring model (known poles,
 * wavenumbers and shapes) with modes 0.1 % apart that differ only in wavenumber. */
#include <stdint.h>
#include <string.h>
#include "ema_test.h"
#include "ema.h"

#define RING_N 16
#define MAX_MODES 12

/* Ring model: tread points 1..N at angles a0 + 360 k / N (in the order given by perm), fixed
 * responses at node 1 (tread, 0 degrees plus a0: a driving point) and node 101 (sidewall, same
 * angle). Mode r: wavenumber n, mass-normalised shape a_t cos(n (theta - a0)) on the tread and a_s
 * on the sidewall point (the cos member of a doublet; the sin member has a node at the
 * responses and leaves no trace in the FRFs). */
typedef struct ring_model {
    size_t n_modes;
    int n[MAX_MODES];
    double f_hz[MAX_MODES], zeta[MAX_MODES], a_t[MAX_MODES], a_s[MAX_MODES];
} ring_model;

static ring_model ring_default(void)
{
    /* a trio 0.1 % and 0.4 % apart (n = 2, 3, 4) and a second family n = 2 */
    static const int n[] = {0, 1, 2, 3, 4, 5, 2, 6};
    static const double f[] = {80.0, 100.0, 150.0, 150.15, 150.6, 200.0, 230.0, 262.0};
    static const double z[] = {0.01, 0.015, 0.02, 0.02, 0.022, 0.03, 0.025, 0.05};
    static const double at[] = {0.10, 0.12, 0.12, 0.11, 0.10, 0.09, 0.08, 0.10};
    static const double as[] = {0.06, 0.07, 0.08, 0.10, 0.12, 0.14, -0.20, 0.05};
    ring_model m;
    m.n_modes = 8;
    for (size_t r = 0; r < m.n_modes; r++)
        m.n[r] = n[r], m.f_hz[r] = f[r], m.zeta[r] = z[r], m.a_t[r] = at[r], m.a_s[r] = as[r];
    return m;
}

static double shape_at(const ring_model *m, size_t r, int node, double theta_rad, double a0_rad)
{
    return node >= 100 ? m->a_s[r] : m->a_t[r] * cos(m->n[r] * (theta_rad - a0_rad));
}

/* Set of the ring model: 2 responses x RING_N references, accelerance, lines 10..340 Hz by
 * 0.25 Hz, complex noise snr_db below each FRF's rms (0: none). */
static ema_frf_set *ring_set(const ring_model *m, double a0_deg, double snr_db, uint64_t seed)
{
    const size_t nl = 1321;
    ema_frf_set *s = NULL;
    assert_int_equal(ema_frf_set_alloc(&s, nl, 2 * RING_N, 0, NULL), EMA_OK);
    s->f0_hz = 10;
    s->df_hz = 0.25;
    s->type = EMA_FRF_ACCELERANCE;
    ema_point pts[RING_N + 1];
    memset(pts, 0, sizeof pts);
    for (int k = 0; k < RING_N; k++) {
        pts[k].node = k + 1;
        snprintf(pts[k].label, sizeof pts[k].label, "T%02d", k + 1);
        snprintf(pts[k].part, sizeof pts[k].part, "tread");
        pts[k].angle_deg = a0_deg + 360.0 * k / RING_N;
        pts[k].direction = EMA_DIR_RADIAL;
    }
    pts[RING_N].node = 101;
    snprintf(pts[RING_N].part, sizeof pts[RING_N].part, "sidewall");
    pts[RING_N].angle_deg = a0_deg;
    pts[RING_N].direction = EMA_DIR_RADIAL;
    assert_int_equal(ema_frf_set_set_points(s, pts, RING_N + 1, NULL), EMA_OK);
    const double a0 = a0_deg * M_PI / 180;
    uint64_t st = seed;
    for (int k = 0; k < RING_N; k++)
        for (int o = 0; o < 2; o++) {
            size_t i = (size_t)(o + 2 * k);
            int resp = o ? 101 : 1;
            s->resp_node[i] = resp;
            s->ref_node[i] = k + 1;
            s->resp_dir[i] = s->ref_dir[i] = EMA_DIR_RADIAL;
            double th = pts[k].angle_deg * M_PI / 180, pw = 0;
            for (size_t l = 0; l < nl; l++) {
                double w = 2 * M_PI * ema_frf_set_freq(s, l);
                double complex iw = I * w, h = 0;
                for (size_t r = 0; r < m->n_modes; r++) {
                    double wn = 2 * M_PI * m->f_hz[r], z = m->zeta[r];
                    double complex lam = -z * wn + I * wn * sqrt(1 - z * z);
                    double complex R = shape_at(m, r, resp, a0, a0) *
                                       shape_at(m, r, k + 1, th, a0) / (2 * I * cimag(lam));
                    h += R / (iw - lam) + conj(R) / (iw - conj(lam));
                }
                h *= iw * iw;
                s->h[l + i * nl] = h;
                pw += creal(h * conj(h));
            }
            if (snr_db > 0) {
                double sd = sqrt(pw / (double)nl) * pow(10, -snr_db / 20) / sqrt(2.0);
                for (size_t l = 0; l < nl; l++)
                    s->h[l + i * nl] += sd * (ema_test_randn(&st) + I * ema_test_randn(&st));
            }
        }
    return s;
}

/* The split inverts exactly: sum over channels of C_c g_c(theta_k) gives back every FRF, for an
 * even and an odd ring, an offset first angle and random data. */
static void split_inverts(void **state)
{
    (void)state;
    for (int N = 9; N <= 12; N += 3) {
        ema_frf_set *s = NULL;
        const size_t nl = 7, nfix = 2;
        assert_int_equal(ema_frf_set_alloc(&s, nl, nfix * (size_t)N, 0, NULL), EMA_OK);
        ema_point pts[12];
        memset(pts, 0, sizeof pts);
        uint64_t rs = 99;
        for (int k = 0; k < N; k++) {
            pts[k].node = 10 + k;
            /* points listed out of angular order */
            pts[k].angle_deg = 7.5 + 360.0 * ((k * 5) % N) / N - (k % 2 ? 360 : 0);
        }
        assert_int_equal(ema_frf_set_set_points(s, pts, (size_t)N, NULL), EMA_OK);
        for (int k = 0; k < N; k++)
            for (size_t f = 0; f < nfix; f++) {
                size_t i = f + nfix * (size_t)k;
                s->resp_node[i] = 200 + (int)f;
                s->ref_node[i] = 10 + k;
                for (size_t l = 0; l < nl; l++)
                    s->h[l + i * nl] = ema_test_randn(&rs) + I * ema_test_randn(&rs);
            }
        ema_wavenumber_split *w = NULL;
        ema_error err;
        assert_int_equal(ema_wavenumber_split_create(s, &w, &err), EMA_OK);
        assert_int_equal(w->n_ring, N);
        assert_int_equal(w->n_channels, N);
        assert_int_equal(w->ring_is_ref, 1);
        double worst = 0;
        for (int k = 0; k < N; k++)
            for (size_t f = 0; f < nfix; f++) {
                size_t i = w->frf_index[f + k * nfix];
                assert_int_equal(s->ref_node[i], w->ring_node[k]);
                for (size_t l = 0; l < nl; l++) {
                    double complex sum = 0;
                    for (size_t c = 0; c < w->n_channels; c++)
                        sum += w->channels[c].frf->h[l + f * nl] *
                               ema_wavenumber_pattern(&w->channels[c], w->ring_angle_rad[k]);
                    double e = cabs(sum - s->h[l + i * nl]);
                    if (e > worst)
                        worst = e;
                }
            }
        print_message("# N = %d: worst |inverse - H| = %.2e\n", N, worst);
        assert_true(worst < 1e-12);
        ema_wavenumber_split_free(w);
        ema_frf_set_free(s);
    }
}

/* A ring model with one mode of wavenumber 3 puts all its energy in channel cos 3. */
static void split_energy(void **state)
{
    (void)state;
    ring_model m = ring_default();
    m.n_modes = 1;
    m.n[0] = 3;
    ema_frf_set *s = ring_set(&m, 0, 0, 1);
    ema_wavenumber_split *w = NULL;
    assert_int_equal(ema_wavenumber_split_create(s, &w, NULL), EMA_OK);
    for (size_t c = 0; c < w->n_channels; c++) {
        const ema_wavenumber_channel *ch = &w->channels[c];
        if (ch->n == 3 && !ch->sine)
            assert_close(ch->energy_ratio, 1.0, 0, 1e-15);
        else
            assert_true(ch->energy_ratio < 1e-24);
    }
    ema_wavenumber_split_free(w);
    ema_frf_set_free(s);
}

/* Sets that are not a ring are refused with a detail that says why. */
static void split_refuses(void **state)
{
    (void)state;
    ring_model m = ring_default();
    ema_frf_set *s = ring_set(&m, 0, 0, 1);
    ema_wavenumber_split *w = NULL;
    ema_error err;
    /* one point 1 degree off its place */
    s->points[5].angle_deg += 1.0;
    assert_int_equal(ema_wavenumber_split_create(s, &w, &err), EMA_EINVAL);
    assert_null(w);
    assert_non_null(strstr(err.detail, "node 6"));
    s->points[5].angle_deg -= 1.0;
    /* two points at one angle */
    double keep = s->points[7].angle_deg;
    s->points[7].angle_deg = s->points[6].angle_deg;
    assert_int_equal(ema_wavenumber_split_create(s, &w, &err), EMA_EINVAL);
    s->points[7].angle_deg = keep;
    /* no angle */
    s->points[2].angle_deg = NAN;
    assert_int_equal(ema_wavenumber_split_create(s, &w, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "node 3 has no angle"));
    s->points[2].angle_deg = 360.0 * 2 / RING_N;
    /* incomplete grid */
    s->n_frf--;
    assert_int_equal(ema_wavenumber_split_create(s, &w, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "complete"));
    s->n_frf++;
    /* one pair twice, another missing: as many FRFs as a complete grid */
    int keep_ref = s->ref_node[3];
    s->ref_node[3] = s->ref_node[1];
    assert_int_equal(ema_wavenumber_split_create(s, &w, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "twice"));
    s->ref_node[3] = keep_ref;
    /* no points table */
    size_t np = s->n_points;
    s->n_points = 0;
    assert_int_equal(ema_wavenumber_split_create(s, &w, &err), EMA_EINVAL);
    s->n_points = np;
    /* the set as built is accepted */
    assert_int_equal(ema_wavenumber_split_create(s, &w, &err), EMA_OK);
    ema_wavenumber_split_free(w);
    ema_frf_set_free(s);
}

/* Identify the ring model's modes per wavenumber; every model mode is found within tol_f, tol_z,
 * with its wavenumber and MAC > min_mac; returns the number of modes found. */
static size_t identify_leak(const ema_frf_set *s, const ring_model *m, int plscf, double tol_f,
                            double tol_z, double min_mac, int assert_all, double leak_ratio,
                            size_t *n_modes)
{
    ema_modal_config cfg = ema_modal_config_default();
    cfg.band_hz[0] = 20;
    cfg.band_hz[1] = 330;
    ema_wavenumber_config wc = ema_wavenumber_config_default();
    wc.plscf = plscf;
    if (leak_ratio >= 0)
        wc.leak_ratio = leak_ratio;
    ema_mode_set *ms = NULL;
    ema_stab_diagram *d = NULL;
    ema_error err;
    ema_status st = ema_wavenumber_modes(s, &cfg, NULL, &wc, &ms, &d, NULL, &err);
    if (st)
        print_message("# %s\n", err.detail);
    assert_int_equal(st, EMA_OK);
    assert_non_null(d);
    assert_true(d->n_poles > 0);
    size_t found = 0;
    for (size_t r = 0; r < m->n_modes; r++) {
        size_t best = 0;
        for (size_t k = 1; k < ms->n_modes; k++)
            if (fabs(ms->modes[k].frequency_hz - m->f_hz[r]) +
                    1e3 * (ms->modes[k].n != m->n[r]) <
                fabs(ms->modes[best].frequency_hz - m->f_hz[r]) +
                    1e3 * (ms->modes[best].n != m->n[r]))
                best = k;
        const ema_mode *md = &ms->modes[best];
        double fe = fabs(md->frequency_hz / m->f_hz[r] - 1);
        double ze = fabs(md->damping_ratio / m->zeta[r] - 1);
        double complex t[RING_N + 1], e[RING_N + 1];
        for (size_t j = 0; j < ms->n_dof; j++) {
            const ema_point *p = ema_mode_set_point(ms, ms->dof_node[j]);
            t[j] = shape_at(m, r, ms->dof_node[j], p->angle_deg * M_PI / 180,
                            s->points[0].angle_deg * M_PI / 180);
            e[j] = md->shape[j];
        }
        double mac = ema_modal_mac(t, e, ms->n_dof);
        print_message("# %s n = %d %7.3f Hz zeta %.4f: n = %d %.4f Hz (%.4f %%), zeta %.5f "
                      "(%.2f %%), MAC %.6f\n", plscf ? "plscf" : "lsce", m->n[r], m->f_hz[r],
                      m->zeta[r], md->n, md->frequency_hz, 100 * fe, md->damping_ratio, 100 * ze,
                      mac);
        int ok = md->n == m->n[r] && fe < tol_f && ze < tol_z && mac > min_mac;
        found += ok;
        if (assert_all) {
            assert_int_equal(md->n, m->n[r]);
            assert_true(fe < tol_f);
            assert_true(ze < tol_z);
            assert_true(mac > min_mac);
        }
    }
    print_message("# %s: %zu modes identified, %zu of the model's %zu matched\n",
                  plscf ? "plscf" : "lsce", ms->n_modes, found, m->n_modes);
    if (assert_all)
        assert_int_equal(ms->n_modes, m->n_modes);
    if (n_modes)
        *n_modes = ms->n_modes;
    ema_mode_set_free(ms);
    ema_stab_diagram_free(d);
    return found;
}

static size_t identify(const ema_frf_set *s, const ring_model *m, int plscf, double tol_f,
                       double tol_z, double min_mac, int assert_all)
{
    return identify_leak(s, m, plscf, tol_f, tol_z, min_mac, assert_all, -1, NULL);
}

/* 40 dB: every mode, the trio 0.1 % and 0.4 % apart included, within 0.05 % and 2 %, shapes
 * MAC > 0.999, nothing else; the sine channels (noise only) give no mode (20 of 20 other seeds:
 * the claim is asserted for three). The whole set by pLSCF with the 16 hammer points as matrix
 * dimension, for comparison, in the output. */
static void ring_40db(void **state)
{
    (void)state;
    ring_model m = ring_default();
    for (uint64_t seed = 105; seed <= 205; seed += 100) {
        ema_frf_set *o = ring_set(&m, 12.0, 40, seed);
        identify(o, &m, 1, 5e-4, 0.02, 0.999, 1);
        ema_frf_set_free(o);
    }
    ema_frf_set *s = ring_set(&m, 12.0, 40, 5);
    identify(s, &m, 1, 5e-4, 0.02, 0.999, 1);
    identify(s, &m, 0, 5e-4, 0.02, 0.999, 0);
    /* without the split */
    ema_modal_config cfg = ema_modal_config_default();
    cfg.band_hz[0] = 20;
    cfg.band_hz[1] = 330;
    cfg.order_max = ema_plscf_default_order_max(s, &cfg);
    ema_stab_diagram *d = NULL;
    double complex *lam = NULL;
    size_t n = 0;
    ema_error err;
    if (ema_plscf_poles(s, &cfg, &d, &err) == EMA_OK &&
        ema_stab_select(d, NULL, &lam, &n, &err) == EMA_OK) {
        size_t hit = 0;
        for (size_t r = 2; r <= 4; r++)
            for (size_t k = 0; k < n; k++)
                if (fabs(cabs(lam[k]) / (2 * M_PI) / m.f_hz[r] - 1) < 5e-4) {
                    hit++;
                    break;
                }
        print_message("# without the split (pLSCF, m = 16): %zu modes, %zu of the trio at "
                      "150-150.6 Hz within 0.05 %%\n", n, hit);
    }
    free(lam);
    ema_stab_diagram_free(d);
    ema_frf_set_free(s);
}

/* 30 dB: every mode within 0.1 % and 5 %, MAC > 0.99, in every seed; a spurious ninth mode in
 * some (5 of 20 other seeds): nothing else in at least half of the four seeds run here. */
static void ring_30db(void **state)
{
    (void)state;
    ring_model m = ring_default();
    enum { NSEED = 4 };
    int exact = 0;
    for (uint64_t i = 0; i < NSEED; i++) {
        ema_frf_set *s = ring_set(&m, 0.0, 30, 17 + 100 * i);
        size_t n_id = 0;
        assert_int_equal(identify_leak(s, &m, 1, 1e-3, 0.05, 0.99, 0, -1, &n_id), m.n_modes);
        exact += n_id == m.n_modes;
        ema_frf_set_free(s);
    }
    print_message("# 30 dB: the 8 modes and nothing else in %d of %d seeds\n", exact, NSEED);
    assert_true(2 * exact >= NSEED);
}

/* A test not exactly axisymmetric: the hammer of point 5 reads 3 % high (its FRFs 3 % low),
 * which leaks every mode into every harmonic about 35 dB down; at 80 dB the estimator finds
 * the leaked poles (more than the 8 modes without the leakage filter), and the filter drops
 * them: the 8 modes and nothing else. */
static void ring_leakage(void **state)
{
    (void)state;
    ring_model m = ring_default();
    ema_frf_set *s = ring_set(&m, 0.0, 80, 29);
    for (size_t i = 0; i < s->n_frf; i++)
        if (s->ref_node[i] == 5)
            for (size_t l = 0; l < s->n_freq; l++)
                s->h[l + i * s->n_freq] /= 1.03;
    size_t n_raw = 0;
    identify_leak(s, &m, 1, 5e-4, 0.02, 0.99, 0, 0, &n_raw);
    print_message("# without the leakage filter: %zu modes\n", n_raw);
    assert_true(n_raw > m.n_modes);
    identify_leak(s, &m, 1, 5e-4, 0.02, 0.999, 1, -1, NULL);
    ema_frf_set_free(s);
}

/* Spatial aliasing: 16 points cannot tell wavenumber 10 from 6, nor 11 from 5. A family crowding
 * below a resonance (n = 5..8 at 170.4-172.9 Hz, 4 % damping, sidewall-dominated; its
 * continuation n = 10, 11 at 173.2-173.4 Hz with a tread amplitude a third of n = 5, 6's) puts
 * an alias 1-1.7 % above the n = 5 and 6 modes in their harmonics, well inside their half-power
 * bandwidth: they come out 0.22-0.25 % high, and neither the spread over orders nor the misfit
 * tells (their statistical sigma is 0.02-0.08 %: the case of same-direction n = 12-15 of the
 * continuous tire on 34 points). The crowd's modes are flagged contaminated with a sigma that
 * covers their error; the modes well below (n = 0..2) are not, and theirs is small and
 * calibrated (errors 0.1-1 sigma). At 40 dB over four noise seeds. */
static void ring_aliasing(void **state)
{
    (void)state;
    static const int n[] = {0, 1, 2, 5, 6, 7, 8, 10, 11};
    static const double f[] = {80.0, 100.0, 130.0, 170.4, 171.5, 172.4, 172.9, 173.2, 173.4};
    static const double at[] = {0.10, 0.12, 0.12, 0.02, 0.014, 0.009, 0.007, 0.0045, 0.004};
    static const double as[] = {0.06, 0.07, 0.08, 0.24, 0.25, 0.25, 0.25, 0.25, 0.25};
    ring_model m;
    m.n_modes = 9;
    for (size_t r = 0; r < m.n_modes; r++)
        m.n[r] = n[r], m.f_hz[r] = f[r], m.zeta[r] = r < 3 ? 0.015 : 0.04, m.a_t[r] = at[r],
        m.a_s[r] = as[r];
    size_t covered = 0, total = 0;
    for (uint64_t seed = 1; seed <= 4; seed++) {
        ema_frf_set *s = ring_set(&m, 0.0, 40, seed * 7919);
        ema_modal_config cfg = ema_modal_config_default();
        cfg.band_hz[0] = 20;
        cfg.band_hz[1] = 330;
        ema_mode_set *ms = NULL;
        ema_error err;
        assert_int_equal(ema_wavenumber_modes(s, &cfg, NULL, NULL, &ms, NULL, NULL, &err), EMA_OK);
        assert_int_equal(ms->ring_points, RING_N);
        assert_string_equal(ms->route, "wavenumber");
        for (size_t r = 0; r < 7; r++) { /* n = 10, 11 fold onto 6, 5 */
            size_t best = SIZE_MAX;
            for (size_t k = 0; k < ms->n_modes; k++)
                if (ms->modes[k].n == m.n[r] &&
                    (best == SIZE_MAX || fabs(ms->modes[k].frequency_hz - m.f_hz[r]) <
                                             fabs(ms->modes[best].frequency_hz - m.f_hz[r])))
                    best = k;
            assert_true(best != SIZE_MAX);
            const ema_mode *md = &ms->modes[best];
            double e = md->frequency_hz - m.f_hz[r], sg = md->frequency_uncertainty_hz;
            print_message("# seed %d n = %d %.2f Hz: %+.4f %% sigma %.4f %% (%.2f), %s\n",
                          (int)seed, m.n[r], m.f_hz[r], 100 * e / m.f_hz[r],
                          100 * sg / m.f_hz[r], fabs(e) / sg,
                          md->contaminated ? "contaminated" : "clean");
            assert_true(isfinite(sg) && sg > 0);
            assert_true(isfinite(md->damping_uncertainty));
            total++;
            covered += fabs(e) <= 3 * sg;
            if (r < 3) {
                assert_int_equal(md->contaminated, 0);
                assert_true(sg < 2e-4 * m.f_hz[r]);
            } else {
                assert_int_equal(md->contaminated, 1);
            }
        }
        ema_mode_set_free(ms);
        ema_frf_set_free(s);
    }
    print_message("# %zu of %zu within 3 sigma\n", covered, total);
    assert_true(covered >= total - 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(split_inverts),
        cmocka_unit_test(split_energy),
        cmocka_unit_test(split_refuses),
        cmocka_unit_test(ring_40db),
        cmocka_unit_test(ring_30db),
        cmocka_unit_test(ring_leakage),
        cmocka_unit_test(ring_aliasing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
