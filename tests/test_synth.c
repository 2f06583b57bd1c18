/* Synthesis from mass-normalised modes reproduces the analytic FRFs of the model; leaving modes
 * out gives the error of their missing contribution; the error measures follow their formulas. */
#include <string.h>
#include "modal_testmodel.h"
#include "ema_test.h"
#include "ema.h"

static ema_mode_set *model_modes(const test_model *m)
{
    ema_mode_set *ms = NULL;
    assert_int_equal(ema_mode_set_alloc(&ms, m->n_modes, m->n_resp, NULL), EMA_OK);
    strcpy(ms->scaling, "mass-normalised");
    for (size_t j = 0; j < m->n_resp; j++) {
        ms->dof_node[j] = (int)j + 1;
        ms->dof_dir[j] = EMA_DIR_AXIAL;
    }
    for (size_t r = 0; r < m->n_modes; r++) {
        ms->modes[r].frequency_hz = m->f_hz[r];
        ms->modes[r].damping_ratio = m->zeta[r];
        for (size_t j = 0; j < m->n_resp; j++)
            ms->modes[r].shape[j] = m->phi[r][j];
    }
    return ms;
}

static void reproduces_the_model(void **state)
{
    (void)state;
    test_model m = tm_default();
    ema_frf_set *ref = tm_make(&m, 10, 0.5, 700, EMA_FRF_MOBILITY, 0, 0.5, 1);
    ema_mode_set *ms = model_modes(&m);
    ema_frf_set *syn = NULL;
    assert_int_equal(ema_synth_frf(ms, NULL, ref, NULL, NULL, &syn, NULL), EMA_OK);
    for (size_t i = 0; i < ref->n_frf; i++) {
        double l2, frac;
        assert_int_equal(ema_synth_error(ref, syn, i, NULL, &l2, &frac, NULL), EMA_OK);
        assert_true(l2 < 1e-10);
        assert_close(frac, 1, 1e-12, 0);
    }
    /* Without mode 1 the error is the norm of mode 1's own contribution. */
    test_model one = m;
    one.n_modes = 1;
    ema_frf_set *m1 = tm_make(&one, 10, 0.5, 700, EMA_FRF_MOBILITY, 0, 0.5, 1);
    int use[6] = {0, 1, 1, 1, 1, 1};
    ema_frf_set *part = NULL;
    assert_int_equal(ema_synth_frf(ms, use, ref, NULL, NULL, &part, NULL), EMA_OK);
    double num = 0, den = 0, l2, frac;
    for (size_t k = 0; k < ref->n_freq; k++) {
        num += creal(m1->h[k] * conj(m1->h[k]));
        den += creal(ref->h[k] * conj(ref->h[k]));
    }
    assert_int_equal(ema_synth_error(ref, part, 0, NULL, &l2, &frac, NULL), EMA_OK);
    assert_close(l2, sqrt(num / den), 1e-9, 0);
    ema_frf_set_free(part);
    ema_frf_set_free(m1);
    ema_frf_set_free(syn);
    ema_mode_set_free(ms);
    ema_frf_set_free(ref);
}

static void refuses_unscaled_and_missing_dofs(void **state)
{
    (void)state;
    test_model m = tm_default();
    ema_frf_set *ref = tm_make(&m, 10, 0.5, 100, EMA_FRF_ACCELERANCE, 0, 0, 1);
    ema_mode_set *ms = model_modes(&m);
    ema_frf_set *syn = NULL;
    ema_error err;
    strcpy(ms->scaling, "unit-max");
    assert_int_equal(ema_synth_frf(ms, NULL, ref, NULL, NULL, &syn, &err), EMA_EINVAL);
    strcpy(ms->scaling, "mass-normalised");
    ms->dof_node[3] = 40;
    assert_int_equal(ema_synth_frf(ms, NULL, ref, NULL, NULL, &syn, &err), EMA_EDIM);
    assert_non_null(strstr(err.detail, "node 4"));
    assert_null(syn);
    ema_mode_set_free(ms);
    ema_frf_set_free(ref);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(reproduces_the_model),
        cmocka_unit_test(refuses_unscaled_and_missing_dofs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
