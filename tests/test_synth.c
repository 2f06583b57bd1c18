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

/* Residuals with the modes fixed: accelerance FRFs of the model plus known lower and upper
 * residual terms per FRF (lower/(i w)^2 + upper in receptance, times (i w)^2); from the modes'
 * synthesis without residuals the fit gives the terms back, and the synthesis with them the
 * FRFs. The model includes two modes 0.02 % apart with different shapes, for which a refit
 * of residues with the same poles (what --fit-residuals did before) is ill-conditioned. */
static void residuals_with_modes_fixed(void **state)
{
    (void)state;
    test_model m = tm_default();
    m.n_modes = 7;
    m.f_hz[6] = m.f_hz[4] * 1.0002;
    m.zeta[6] = m.zeta[4];
    for (size_t j = 0; j < m.n_resp; j++)
        m.phi[6][j] = (j % 2 ? 0.3 : -0.3) * m.phi[4][(j + 1) % m.n_resp];
    ema_frf_set *ref = tm_make(&m, 20, 0.5, 600, EMA_FRF_ACCELERANCE, 0, 0, 1);
    double lower[TM_MAX_DOF * 4], upper[TM_MAX_DOF * 4];
    for (size_t i = 0; i < ref->n_frf; i++) {
        double l = 2e-3 * (double)(i + 1) * (i % 2 ? -1 : 1), u = 3e-8 * (double)(i + 2);
        for (size_t k = 0; k < ref->n_freq; k++) {
            double complex iw = I * 2 * M_PI * ema_frf_set_freq(ref, k);
            ref->h[k + i * ref->n_freq] += iw * iw * (l / (iw * iw) + u);
        }
        lower[i] = l, upper[i] = u;
    }
    ema_mode_set *ms = model_modes(&m);
    ema_frf_set *syn = NULL, *full = NULL;
    assert_int_equal(ema_synth_frf(ms, NULL, ref, NULL, NULL, &syn, NULL), EMA_OK);
    double lo[TM_MAX_DOF * 4], up[TM_MAX_DOF * 4];
    assert_int_equal(ema_synth_fit_residuals(ref, syn, NULL, lo, up, NULL), EMA_OK);
    for (size_t i = 0; i < ref->n_frf; i++) {
        assert_close(lo[i], lower[i], 1e-8, 0);
        assert_close(up[i], upper[i], 1e-8, 0);
    }
    assert_int_equal(ema_synth_frf(ms, NULL, ref, lo, up, &full, NULL), EMA_OK);
    for (size_t i = 0; i < ref->n_frf; i++) {
        double l2, frac;
        assert_int_equal(ema_synth_error(ref, full, i, NULL, &l2, &frac, NULL), EMA_OK);
        assert_true(l2 < 1e-9);
    }
    /* a set of another length is refused */
    ema_error err;
    ref->n_frf--;
    assert_int_equal(ema_synth_fit_residuals(ref, syn, NULL, lo, up, &err), EMA_EDIM);
    ref->n_frf++;
    ema_frf_set_free(full);
    ema_frf_set_free(syn);
    ema_mode_set_free(ms);
    ema_frf_set_free(ref);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(reproduces_the_model),
        cmocka_unit_test(residuals_with_modes_fixed),
        cmocka_unit_test(refuses_unscaled_and_missing_dofs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
