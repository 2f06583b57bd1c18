/* Identification on real measured accelerances (tests/data/frf-roving3: roving hammer, response at
 * the driving point node 1, references 1..3; resonances near 142, 279, 460, 687 and 959 Hz):
 * the five modes are found near the documented frequencies, and the FRFs synthesised from them
 * fit the measured ones in the band. */
#include <string.h>
#include "ema_test.h"
#include "ema.h"

static ema_frf_set *read_roving3(void)
{
    ema_frf_set *s = NULL;
    assert_int_equal(ema_frf_set_alloc(&s, 1001, 3, 0, NULL), EMA_OK);
    s->f0_hz = 0;
    s->df_hz = 1;
    s->type = EMA_FRF_ACCELERANCE;
    for (int i = 0; i < 3; i++) {
        char rel[64], path[512], line[256];
        snprintf(rel, sizeof rel, "frf-roving3/accelerance_ref%d_rsp1.csv", i + 1);
        FILE *fp = fopen(ema_test_data(path, sizeof path, rel), "r");
        assert_non_null(fp);
        assert_non_null(fgets(line, sizeof line, fp));
        for (int k = 0; k < 1001; k++) {
            double f, re, im;
            assert_non_null(fgets(line, sizeof line, fp));
            assert_int_equal(sscanf(line, "%lf,%lf,%lf", &f, &re, &im), 3);
            assert_close(f, k, 0, 1e-9);
            s->h[k + (size_t)i * 1001] = re + I * im;
        }
        fclose(fp);
        s->resp_node[i] = 1;
        s->resp_dir[i] = EMA_DIR_AXIAL;
        s->ref_node[i] = i + 1;
        s->ref_dir[i] = EMA_DIR_AXIAL;
    }
    return s;
}

static void five_modes_and_synthesis_fit(void **state)
{
    (void)state;
    ema_frf_set *s = read_roving3();
    ema_modal_config cfg = ema_modal_config_default();
    cfg.band_hz[0] = 50;
    cfg.band_hz[1] = 1000;
    cfg.order_max = 40;
    ema_stab_diagram *d = NULL;
    ema_error err;
    assert_int_equal(ema_lsce_poles(s, &cfg, &d, &err), EMA_OK);
    double complex *lam = NULL;
    size_t n = 0;
    assert_int_equal(ema_stab_select(d, NULL, &lam, &n, &err), EMA_OK);
    ema_lsfd_result *fit = NULL;
    assert_int_equal(ema_lsfd_fit(s, cfg.band_hz, lam, n, 1, &fit, &err), EMA_OK);
    ema_mode_set *ms = NULL;
    assert_int_equal(ema_modal_modes(s, fit, "lsce", &ms, &err), EMA_OK);
    assert_string_equal(ms->scaling, "mass-normalised");
    assert_int_equal(ms->n_dof, 3); /* by reciprocity, the three hammer points */
    const double doc[5] = {142, 279, 460, 687, 959};
    for (size_t k = 0; k < ms->n_modes; k++)
        print_message("# mode %zu: %.2f Hz, zeta %.4f, MPC %.3f, MPD %.1f deg\n", k + 1,
                      ms->modes[k].frequency_hz, ms->modes[k].damping_ratio, ms->modes[k].mpc,
                      ms->modes[k].mpd_deg);
    for (int r = 0; r < 5; r++) {
        size_t best = 0;
        for (size_t k = 1; k < ms->n_modes; k++)
            if (fabs(ms->modes[k].frequency_hz - doc[r]) < fabs(ms->modes[best].frequency_hz - doc[r]))
                best = k;
        assert_close(ms->modes[best].frequency_hz, doc[r], 0.01, 0); /* README: "near" */
        assert_true(ms->modes[best].damping_ratio > 0 && ms->modes[best].damping_ratio < 0.1);
    }
    ema_frf_set *syn = NULL;
    assert_int_equal(ema_synth_frf(ms, NULL, s, fit->lower, fit->upper, &syn, &err), EMA_OK);
    for (size_t i = 0; i < 3; i++) {
        double l2, frac;
        assert_int_equal(ema_synth_error(s, syn, i, cfg.band_hz, &l2, &frac, &err), EMA_OK);
        print_message("# FRF %zu: error %.2f %% (%.1f dB), FRAC %.4f\n", i + 1, 100 * l2,
                      20 * log10(l2), frac);
        /* Measured: 8.8 %, 14.2 %, 4.3 % (FRAC 0.992, 0.980, 0.998); asserted with margin. */
        assert_true(l2 < 0.20);
        assert_true(frac > 0.97);
    }
    ema_frf_set_free(syn);
    ema_mode_set_free(ms);
    ema_lsfd_result_free(fit);
    free(lam);
    ema_stab_diagram_free(d);
    ema_frf_set_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(five_modes_and_synthesis_fit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
