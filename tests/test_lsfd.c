/* LSFD (lib/src/lsfd.c) on noise-free FRFs built here from known poles, residues and residuals:
 * the fit must give them back, and the mode set the shapes that made the residues. */
#include <string.h>

#include "ema_test.h"
#include "ema/modal.h"

#define TWO_PI 6.283185307179586
enum { NM = 3, NR = 4 }; /* modes; responses (node 1 is also the reference) */

static const double F_HZ[NM] = {61.7, 133.9, 212.4}, ZETA[NM] = {0.011, 0.018, 0.027};
static const double PHI[NM][NR] = {{0.21, 0.37, -0.18, 0.52},
                                   {-0.44, 0.12, 0.39, 0.07},
                                   {0.16, -0.31, 0.28, 0.45}};
/* lower residual (m/N (rad/s)^2) and upper residual (m/N) of each FRF */
static const double LOWER[NR] = {2.1e2, -3.7e2, 1.4e2, 0.6e2},
                    UPPER[NR] = {-4.2e-7, 2.9e-7, 1.1e-7, -0.8e-7};

static double complex pole(int r)
{
    double wn = TWO_PI * F_HZ[r];
    return -ZETA[r] * wn + I * wn * sqrt(1 - ZETA[r] * ZETA[r]);
}

/* Accelerance of node i + 1 to a force at node 1: (i w)^2 times the receptance
 * sum_r R/(i w - l) + conj(R)/(i w - conj(l)) + L/(i w)^2 + U, R = phi_i phi_1 / (2 i w_d);
 * with an exponential window every pole moves left by 1/tau, the residues stay. */
static ema_frf_set *make_set(int residuals, double tau_s)
{
    ema_frf_set *s = NULL;
    assert_int_equal(ema_frf_set_alloc(&s, 1161, NR, 0, NULL), EMA_OK);
    s->f0_hz = 10.0;
    s->df_hz = 0.25;
    s->type = EMA_FRF_ACCELERANCE;
    s->exp_window_tau_s = tau_s;
    for (int i = 0; i < NR; i++) {
        s->resp_node[i] = i + 1, s->resp_dir[i] = EMA_DIR_RADIAL;
        s->ref_node[i] = 1, s->ref_dir[i] = EMA_DIR_RADIAL;
        for (size_t k = 0; k < s->n_freq; k++) {
            double complex iw = I * TWO_PI * ema_frf_set_freq(s, k), h = 0;
            for (int r = 0; r < NM; r++) {
                double complex l = pole(r);
                double complex R = PHI[r][i] * PHI[r][0] / (2 * I * cimag(l));
                if (tau_s > 0)
                    l -= 1 / tau_s;
                h += R / (iw - l) + conj(R) / (iw - conj(l));
            }
            if (residuals)
                h += LOWER[i] / (iw * iw) + UPPER[i];
            s->h[k + (size_t)i * s->n_freq] = iw * iw * h;
        }
    }
    return s;
}

static void measured_poles(double tau_s, double complex *lam)
{
    for (int r = 0; r < NM; r++)
        lam[r] = pole(r) - (tau_s > 0 ? 1 / tau_s : 0);
}

/* Residues and both residuals back to rounding. */
static void residues_and_residuals(void **state)
{
    (void)state;
    ema_frf_set *s = make_set(1, 0);
    double complex lam[NM];
    measured_poles(0, lam);
    ema_lsfd_result *fit = NULL;
    ema_error err;
    assert_int_equal(ema_lsfd_fit(s, NULL, lam, NM, 1, &fit, &err), EMA_OK);
    assert_int_equal(fit->n_modes, NM);
    assert_int_equal(fit->n_frf, NR);
    for (int i = 0; i < NR; i++) {
        for (int r = 0; r < NM; r++) {
            double complex want = PHI[r][i] * PHI[r][0] / (2 * I * cimag(lam[r]));
            double complex got = fit->residue[i + r * NR];
            if (!(cabs(got - want) <= 1e-8 * cabs(want)))
                fail_msg("FRF %d mode %d: residue %g%+gi, expected %g%+gi", i + 1, r + 1,
                         creal(got), cimag(got), creal(want), cimag(want));
        }
        assert_close(fit->lower[i], LOWER[i], 1e-7, 0);
        assert_close(fit->upper[i], UPPER[i], 1e-7, 0);
    }
    assert_close(fit->band_hz[0], 10.0, 0, 1e-12); /* the whole axis */
    assert_close(fit->band_hz[1], 300.0, 0, 1e-12);
    ema_lsfd_result_free(fit);
    /* without residuals, FRFs that have none: the residues again */
    ema_frf_set_free(s);
    s = make_set(0, 0);
    assert_int_equal(ema_lsfd_fit(s, NULL, lam, NM, 0, &fit, &err), EMA_OK);
    for (int i = 0; i < NR; i++)
        for (int r = 0; r < NM; r++) {
            double complex want = PHI[r][i] * PHI[r][0] / (2 * I * cimag(lam[r]));
            assert_true(cabs(fit->residue[i + r * NR] - want) <= 1e-8 * cabs(want));
        }
    ema_lsfd_result_free(fit);
    ema_frf_set_free(s);
}

/* The mode set: frequencies and damping of the structure (the window's damping removed),
 * shapes phi mass-normalised through the driving point, MPC 1 for these real modes. */
static void modes_from_the_fit(void **state)
{
    (void)state;
    const double tau = 0.31;
    ema_frf_set *s = make_set(1, tau);
    double complex lam[NM];
    measured_poles(tau, lam);
    ema_lsfd_result *fit = NULL;
    ema_error err;
    assert_int_equal(ema_lsfd_fit(s, NULL, lam, NM, 1, &fit, &err), EMA_OK);
    ema_mode_set *ms = NULL;
    assert_int_equal(ema_modal_modes(s, fit, "lsce", &ms, &err), EMA_OK);
    assert_string_equal(ms->scaling, "mass-normalised");
    assert_string_equal(ms->frf_type, "accelerance");
    assert_int_equal(ms->n_modes, NM);
    assert_int_equal(ms->n_dof, NR);
    for (int r = 0; r < NM; r++) {
        const ema_mode *m = &ms->modes[r];
        assert_close(m->frequency_hz, F_HZ[r], 1e-12, 0);
        assert_close(m->damping_ratio, ZETA[r], 1e-9, 0);
        assert_close(m->mpc, 1.0, 1e-9, 0);
        double sign = creal(m->shape[0]) * PHI[r][0] > 0 ? 1 : -1;
        for (int j = 0; j < NR; j++) {
            assert_int_equal(ms->dof_node[j], j + 1);
            assert_close(creal(m->shape[j]), sign * PHI[r][j], 1e-8, 1e-12);
            assert_close(cimag(m->shape[j]), 0, 0, 1e-8);
        }
    }
    ema_mode_set_free(ms);
    ema_lsfd_result_free(fit);
    ema_frf_set_free(s);
}

/* Poles the fit cannot take. */
static void refused_poles(void **state)
{
    (void)state;
    ema_frf_set *s = make_set(1, 0);
    double complex lam[NM];
    measured_poles(0, lam);
    ema_lsfd_result *fit = (ema_lsfd_result *)1;
    ema_error err;
    assert_int_equal(ema_lsfd_fit(s, NULL, lam, 0, 1, &fit, &err), EMA_EINVAL);
    assert_null(fit);
    double complex neg[1] = {conj(lam[0])};
    assert_int_equal(ema_lsfd_fit(s, NULL, neg, 1, 1, &fit, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "expected Im > 0"));
    ema_frf_set_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(residues_and_residuals),
        cmocka_unit_test(modes_from_the_fit),
        cmocka_unit_test(refused_poles),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
