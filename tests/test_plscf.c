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
    errs e = {0, 0, 1, 0, 0};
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

/* 40 dB, band 20-330 Hz: every mode (the pair 0.5 % apart resolved), nothing else;
 * frequency < 0.05 %, damping < 2 %, MAC > 0.999. */
static void snr40_full_band(void **state)
{
    (void)state;
    test_model m = tm_default();
    ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, 40, 0, 11);
    ema_modal_config cfg = band_cfg(20, 330, 20);
    errs e = identify(s, &m, &cfg, 1);
    ema_modal_config cl = band_cfg(20, 330, 40);
    identify(s, &m, &cl, 0);
    assert_int_equal(e.n_found, m.n_modes);
    assert_int_equal(e.n_matched, m.n_modes);
    assert_true(e.freq < 5e-4);
    assert_true(e.damp < 0.02);
    assert_true(e.mac > 0.999);
    ema_frf_set_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(snr40_full_band),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
