/* pLSCF (PolyMAX) poles, stabilization, selection and LSFD on FRFs of analytic modal models
 * (independent truth: the model's poles and shapes), each case also run with LSCE on the same
 * data for comparison in the output. */
#include <string.h>
#include "modal_testmodel.h"
#include "ema_test.h"
#include "ema.h"

typedef struct errs {
    double freq, damp, mac; /* worst relative frequency and damping error, worst MAC */
    size_t n_found;         /* modes selected */
    size_t n_matched;       /* model modes in the band with a selected mode within 0.1 % */
    double fe[TM_MAX_MODES], de[TM_MAX_MODES]; /* per model mode (NaN outside the band) */
} errs;

typedef ema_status (*poles_fn)(const ema_frf_set *, const ema_modal_config *,
                               ema_stab_diagram **, ema_error *);

/* Poles + automatic selection + LSFD; the model's modes inside the band against the nearest
 * identified ones. */
static errs identify(const ema_frf_set *s, const test_model *m, const ema_modal_config *cfg,
                     int plscf)
{
    const char *name = plscf ? "plscf" : "lsce";
    poles_fn fn = plscf ? ema_plscf_poles : ema_lsce_poles;
    ema_stab_diagram *d = NULL;
    ema_error err;
    errs e = {0, 0, 1, 0, 0, {0}, {0}};
    for (size_t r = 0; r < TM_MAX_MODES; r++)
        e.fe[r] = e.de[r] = NAN;
    ema_status st = fn(s, cfg, &d, &err);
    if (st) {
        print_message("# %s: poles: %s\n", name, err.detail);
        e.freq = e.damp = INFINITY, e.mac = 0;
        return e;
    }
    double complex *lam = NULL;
    size_t n = 0;
    if (ema_stab_select(d, NULL, &lam, &n, &err)) {
        print_message("# %s: selection: %s\n", name, err.detail);
        ema_stab_diagram_free(d);
        e.freq = e.damp = INFINITY, e.mac = 0;
        return e;
    }
    ema_lsfd_result *fit = NULL;
    assert_int_equal(ema_lsfd_fit(s, cfg->band_hz, lam, n, 1, &fit, &err), EMA_OK);
    ema_mode_set *ms = NULL;
    assert_int_equal(ema_modal_modes(s, fit, name, &ms, &err), EMA_OK);
    e.n_found = ms->n_modes;
    for (size_t r = 0; r < m->n_modes; r++) {
        if (m->f_hz[r] < d->band_hz[0] || m->f_hz[r] > d->band_hz[1])
            continue;
        size_t k = tm_nearest(ms, m->f_hz[r]);
        double fe = fabs(ms->modes[k].frequency_hz - m->f_hz[r]) / m->f_hz[r];
        double de = fabs(ms->modes[k].damping_ratio - m->zeta[r]) / m->zeta[r];
        double mac = tm_mac(m, r, ms, k);
        print_message("# %-5s %7.3f Hz zeta %.4f: f %.4f Hz (%.4f %%), zeta %.5f (%.2f %%), "
                      "MAC %.6f\n", name, m->f_hz[r], m->zeta[r], ms->modes[k].frequency_hz,
                      100 * fe, ms->modes[k].damping_ratio, 100 * de, mac);
        e.n_matched += fe < 1e-3;
        e.fe[r] = fe, e.de[r] = de;
        if (fe > e.freq) e.freq = fe;
        if (de > e.damp) e.damp = de;
        if (mac < e.mac) e.mac = mac;
    }
    print_message("# %-5s %zu modes selected, worst: f %.4f %%, zeta %.2f %%, MAC %.6f\n", name,
                  e.n_found, 100 * e.freq, 100 * e.damp, e.mac);
    free(lam);
    ema_lsfd_result_free(fit);
    ema_stab_diagram_free(d);
    ema_mode_set_free(ms);
    return e;
}

static size_t modes_in(const test_model *m, double lo, double hi)
{
    size_t n = 0;
    for (size_t r = 0; r < m->n_modes; r++)
        n += m->f_hz[r] >= lo && m->f_hz[r] <= hi;
    return n;
}

static ema_modal_config band_cfg(double lo, double hi, int order_max)
{
    ema_modal_config cfg = ema_modal_config_default();
    cfg.band_hz[0] = lo;
    cfg.band_hz[1] = hi;
    cfg.order_max = order_max;
    return cfg;
}

/* Noise claims hold over seeds, not for one: each SNR is run with NSEED noise seeds (LSCE on the
 * first, for comparison in the output), and the median and the worst error are asserted. The
 * bounds come from a run over 40 other seeds (the figures in each test's comment): a bound on the
 * median near the 90th percentile of the single-seed errors, on the worst about 1.5 times their
 * largest. */
enum { NSEED = 6 };

static void seed_claims(double snr_db, uint64_t seed0, const double fb[2], const double db[2],
                        const double mb[2])
{
    test_model m = tm_default();
    double fe[NSEED], de[NSEED], mac[NSEED], fw = 0, dw = 0, mw = 1;
    for (int i = 0; i < NSEED; i++) {
        ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, snr_db, 0,
                                 seed0 + (uint64_t)i);
        ema_modal_config cfg = band_cfg(20, 330, 20);
        print_message("# SNR %g dB, seed %llu\n", snr_db, (unsigned long long)(seed0 + i));
        errs e = identify(s, &m, &cfg, 1);
        if (i == 0) {
            ema_modal_config cl = band_cfg(20, 330, 40);
            identify(s, &m, &cl, 0);
        }
        assert_int_equal(e.n_found, m.n_modes); /* every mode, nothing else: 40 of 40 seeds */
        assert_int_equal(e.n_matched, m.n_modes);
        fe[i] = e.freq, de[i] = e.damp, mac[i] = e.mac;
        fw = fmax(fw, e.freq), dw = fmax(dw, e.damp), mw = fmin(mw, e.mac);
        ema_frf_set_free(s);
    }
    double fm = ema_test_median(fe, NSEED), dm = ema_test_median(de, NSEED),
           mm = ema_test_median(mac, NSEED);
    print_message("# %g dB over %d seeds: frequency error median %.3g, worst %.3g; damping %.3g, "
                  "%.3g; MAC %.5f, lowest %.5f\n", snr_db, NSEED, fm, fw, dm, dw, mm, mw);
    assert_true(fm < fb[0] && fw < fb[1]);
    assert_true(dm < db[0] && dw < db[1]);
    assert_true(mm > mb[0] && mw > mb[1]);
}

/* 40 dB, band 20-330 Hz: every mode (the pair 0.5 % apart resolved), nothing else. 40 seeds:
 * frequency error median 2.6e-5, largest 7.1e-5; damping 1.3 %, 2.4 %; MAC 0.9997, lowest
 * 0.9991. */
static void snr40_full_band(void **state)
{
    (void)state;
    seed_claims(40, 6011, (const double[]){1e-4, 5e-4}, (const double[]){0.02, 0.035},
                (const double[]){0.9995, 0.998});
}

/* 30 dB: every mode, looser tolerances (the damping of the lightly damped close pair is about
 * 10 % off, LSCE's 4 %). 40 seeds: frequency error median 9.3e-5, largest 2.3e-4; damping 11.5 %,
 * 14.2 %; MAC 0.977, lowest 0.966. */
static void snr30(void **state)
{
    (void)state;
    seed_claims(30, 6023, (const double[]){2e-4, 4e-4}, (const double[]){0.14, 0.2},
                (const double[]){0.97, 0.95});
}

/* Bands far above 0 Hz: 130-320 Hz (dt = 1/(2 f_hi)) and 200-330 Hz, where band-pass sampling
 * folds the band onto [pi, 2 pi] (k = 1, B = 165 Hz). */
static void zoom_bands(void **state)
{
    (void)state;
    test_model m = tm_default();
    ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, 40, 0, 31);
    const double lo[] = {130, 200}, hi[] = {320, 330};
    for (int c = 0; c < 2; c++) {
        print_message("# band %g-%g Hz\n", lo[c], hi[c]);
        ema_modal_config cfg = band_cfg(lo[c], hi[c], 20);
        errs e = identify(s, &m, &cfg, 1);
        identify(s, &m, &cfg, 0);
        assert_int_equal(e.n_found, modes_in(&m, lo[c], hi[c]));
        assert_int_equal(e.n_matched, modes_in(&m, lo[c], hi[c]));
        assert_true(e.freq < 5e-4);
        assert_true(e.damp < 0.02);
        assert_true(e.mac > 0.999);
    }
    ema_frf_set_free(s);
}

/* Damping 0.5 to 5 %, the 5 % mode at 281 Hz near the band edge (LSCE misses it): every mode
 * within 0.05 % in frequency; damping within 3 % (measured: 2.0 % on the close pair's 1 % mode,
 * 0.1 % on the 5 % mode). */
static void heavy_damping(void **state)
{
    (void)state;
    test_model m = tm_default();
    const double z[] = {0.005, 0.01, 0.012, 0.025, 0.035, 0.05};
    for (size_t r = 0; r < m.n_modes; r++) {
        for (size_t i = 0; i < m.n_resp; i++)
            m.phi[r][i] *= sqrt(z[r] / m.zeta[r]);
        m.zeta[r] = z[r];
    }
    ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, 40, 0, 61);
    ema_modal_config cfg = band_cfg(20, 330, 20);
    errs e = identify(s, &m, &cfg, 1);
    ema_modal_config cl = band_cfg(20, 330, 40);
    errs el = identify(s, &m, &cl, 0);
    print_message("# heavy damping: pLSCF %zu of %zu model modes within 0.1 %%, LSCE %zu\n",
                  e.n_matched, m.n_modes, el.n_matched);
    assert_int_equal(e.n_matched, m.n_modes);
    assert_true(e.freq < 5e-4);
    assert_true(e.damp < 0.03);
    assert_true(e.mac > 0.998);
    ema_frf_set_free(s);
}

/* The exponential window's damping 1/tau is removed from every pole. */
static void exp_window_removed(void **state)
{
    (void)state;
    test_model m = tm_default();
    ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, 40, 1.0, 43);
    ema_modal_config cfg = band_cfg(20, 330, 20);
    errs e = identify(s, &m, &cfg, 1);
    assert_int_equal(e.n_matched, m.n_modes);
    assert_true(e.freq < 5e-4);
    assert_true(e.damp < 0.02);
    ema_frf_set_free(s);
}

/* Either side of the 6 x 2 grid as the matrix dimension, and the scalar common denominator
 * (one reference, receptance). */
static void dimensions(void **state)
{
    (void)state;
    test_model m = tm_default();
    ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, 40, 0, 47);
    ema_modal_config cfg = band_cfg(20, 330, 20);
    assert_int_equal(ema_plscf_dimension(s, &cfg), 6);
    cfg.plscf_dimension = EMA_PLSCF_DIM_REFERENCES;
    assert_int_equal(ema_plscf_dimension(s, &cfg), 2);
    cfg.plscf_dimension = EMA_PLSCF_DIM_SMALLER;
    assert_int_equal(ema_plscf_dimension(s, &cfg), 2);
    cfg.order_max = 40;
    print_message("# m = 2 (the references)\n");
    errs e = identify(s, &m, &cfg, 1); /* measured: damping 2.7 % off on the close pair */
    assert_int_equal(e.n_matched, m.n_modes);
    assert_true(e.freq < 5e-4);
    assert_true(e.damp < 0.05);
    assert_true(e.mac > 0.998);
    cfg.polyreference = 0;
    assert_int_equal(ema_plscf_dimension(s, &cfg), 1);
    ema_frf_set_free(s);

    m.n_ref = 1;
    s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_RECEPTANCE, 40, 0, 53);
    cfg = band_cfg(20, 330, 60); /* real coefficients: order 2 p for p poles in the band */
    assert_int_equal(ema_plscf_dimension(s, &cfg), 1);
    print_message("# m = 1 (one reference, receptance)\n");
    e = identify(s, &m, &cfg, 1);
    identify(s, &m, &cfg, 0);
    /* measured: the close pair's damping 14 % and 8 % off (LSCE: 0.8 %), the rest within 0.1 % */
    assert_int_equal(e.n_matched, m.n_modes);
    assert_true(e.freq < 5e-4);
    assert_true(e.damp < 0.3);
    assert_true(e.de[0] < 0.01 && e.de[3] < 0.01 && e.de[4] < 0.01 && e.de[5] < 0.01);
    assert_true(e.mac > 0.95);
    ema_frf_set_free(s);
}

/* Coherence weighting: lines 225-245 Hz carry noise 50 dB above the rest (10 dB above the
 * FRFs' rms); the coherence is the one output noise of that variance gives,
 * |H|^2 / (|H|^2 + var). With 1/variance weights the 211.9 Hz mode next to those lines is
 * estimated as from clean data (measured: 0.0001 % and 0.35 % against 0.026 % and 1.7 % with
 * unit weights); the close pair's damping gets worse (10 % against 2 %: the weights shift the
 * balance between the two outputs, and the equation-error problem is not a maximum-likelihood
 * one). */
static void coherence_weighting(void **state)
{
    (void)state;
    test_model m = tm_default();
    ema_frf_set *clean = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, 40, 0, 67);
    ema_frf_set *s = NULL;
    assert_int_equal(ema_frf_set_alloc(&s, clean->n_freq, clean->n_frf, 1, NULL), EMA_OK);
    memcpy(s->h, clean->h, clean->n_freq * clean->n_frf * sizeof *s->h);
    memcpy(s->resp_node, clean->resp_node, clean->n_frf * sizeof *s->resp_node);
    memcpy(s->ref_node, clean->ref_node, clean->n_frf * sizeof *s->ref_node);
    memcpy(s->resp_dir, clean->resp_dir, clean->n_frf * sizeof *s->resp_dir);
    memcpy(s->ref_dir, clean->ref_dir, clean->n_frf * sizeof *s->ref_dir);
    s->df_hz = clean->df_hz;
    s->type = clean->type;
    uint64_t seed = 71;
    for (size_t i = 0; i < s->n_frf; i++) {
        double pw = 0;
        for (size_t k = 0; k < s->n_freq; k++)
            pw += creal(s->h[k + i * s->n_freq] * conj(s->h[k + i * s->n_freq]));
        double sd0 = sqrt(pw / (double)s->n_freq) * 0.01 / sqrt(2.0);
        for (size_t k = 0; k < s->n_freq; k++) {
            double f = ema_frf_set_freq(s, k);
            double sd = f >= 225 && f <= 245 ? 300 * sd0 : sd0;
            double complex *h = &s->h[k + i * s->n_freq];
            double h2 = creal(*h * conj(*h));
            s->coherence[k + i * s->n_freq] = h2 / (h2 + 2 * sd * sd);
            *h += sd * (ema_test_randn(&seed) + I * ema_test_randn(&seed));
        }
    }
    ema_modal_config cfg = band_cfg(20, 330, 20);
    print_message("# unit weights\n");
    errs eu = identify(s, &m, &cfg, 1);
    cfg.plscf_weighting = EMA_PLSCF_WEIGHT_COHERENCE;
    print_message("# coherence weights\n");
    errs ew = identify(s, &m, &cfg, 1);
    assert_int_equal(eu.n_matched, m.n_modes);
    assert_int_equal(ew.n_matched, m.n_modes);
    assert_true(ew.freq < 5e-4);
    assert_true(ew.fe[4] < 2e-5 && ew.fe[4] < eu.fe[4] / 10);
    assert_true(ew.de[4] < 0.01 && ew.de[4] < eu.de[4] / 2);
    ema_frf_set_free(s);
    ema_frf_set_free(clean);
}

/* The clear-diagram basis (z = exp(-i w dt), A_p = I): computational poles come out unstable,
 * so at order 20 (120 poles) the band holds hardly more physical poles than modes, against
 * about 60 with the default basis; its poles are less accurate (measured: 0.024 % and 2.2 %
 * against 0.0022 % and 0.74 %). */
static void clear_diagram(void **state)
{
    (void)state;
    test_model m = tm_default();
    ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, 40, 0, 11);
    size_t n20[2] = {0, 0};
    errs e[2];
    for (int v = 0; v < 2; v++) {
        ema_modal_config cfg = band_cfg(20, 330, 20);
        cfg.plscf_clear_diagram = v;
        ema_stab_diagram *d = NULL;
        assert_int_equal(ema_plscf_poles(s, &cfg, &d, NULL), EMA_OK);
        for (size_t i = 0; i < d->n_poles; i++)
            n20[v] += d->poles[i].order == 20;
        ema_stab_diagram_free(d);
        print_message("# %s basis: %zu physical poles at order 20\n", v ? "clear-diagram" : "default",
                      n20[v]);
        e[v] = identify(s, &m, &cfg, 1);
    }
    assert_true(n20[1] <= 2 * m.n_modes);
    assert_true(n20[0] > 4 * m.n_modes);
    assert_int_equal(e[1].n_matched, m.n_modes);
    assert_true(e[1].freq < 5e-4);
    assert_true(e[1].damp < 0.04);
    assert_true(e[0].freq < e[1].freq);
    ema_frf_set_free(s);
}

static void bad_settings(void **state)
{
    (void)state;
    test_model m = tm_default();
    ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, 40, 0, 53);
    ema_modal_config cfg = band_cfg(100, 101, 10);
    ema_stab_diagram *d = NULL;
    ema_error err;
    assert_int_equal(ema_plscf_poles(s, &cfg, &d, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "band"));
    cfg = band_cfg(100, 105, 40); /* 21 lines x 2 outputs, 6 x 6 matrices */
    assert_int_equal(ema_plscf_poles(s, &cfg, &d, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "order"));
    cfg = band_cfg(20, 330, 10);
    cfg.plscf_dimension = 7;
    assert_int_equal(ema_plscf_poles(s, &cfg, &d, &err), EMA_EINVAL);
    assert_null(d);
    cfg = band_cfg(20, 330, 10);
    assert_int_equal(ema_plscf_default_order_max(s, &cfg), 20); /* 120 / 6 */
    ema_frf_set_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(snr40_full_band),
        cmocka_unit_test(snr30),
        cmocka_unit_test(zoom_bands),
        cmocka_unit_test(heavy_damping),
        cmocka_unit_test(exp_window_removed),
        cmocka_unit_test(dimensions),
        cmocka_unit_test(coherence_weighting),
        cmocka_unit_test(clear_diagram),
        cmocka_unit_test(bad_settings),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
