/* Stabilization diagrams, pole classes and selection (lib/src/stab.c) on poles given by hand, and
 * the MAC, MPC and MPD indicators against their closed forms. */
#include <string.h>

#include "ema_test.h"
#include "ema/modal.h"
#include "modal_private.h"

#define TWO_PI 6.283185307179586

/* MAC = |a^H b|^2 / (a^H a b^H b): the conjugate matters for complex vectors. */
static void mac_closed_form(void **state)
{
    (void)state;
    const double complex a[2] = {1, I}, b[2] = {1, I}, c[2] = {1, 1}, d[3] = {1, 2, 3},
                         e[3] = {-2.5 * I, -5 * I, -7.5 * I};
    assert_close(ema_modal_mac(a, b, 2), 1.0, 1e-15, 0); /* a^T b = 0 without the conjugate */
    assert_close(ema_modal_mac(a, c, 2), 0.5, 1e-15, 0); /* |1 + i|^2 / (2 * 2) */
    assert_close(ema_modal_mac(d, e, 3), 1.0, 1e-15, 0); /* a complex multiple */
    const double complex f[3] = {1, 0, -1};
    assert_close(ema_modal_mac(d, f, 3), 4.0 / (14 * 2), 1e-15, 0);
    const double complex z[2] = {0, 0};
    assert_true(ema_modal_mac(a, z, 2) == 0);
}

/* MPC = ((l1 - l2) / (l1 + l2))^2 with l1, l2 the eigenvalues of the 2 x 2 real/imaginary
 * scatter matrix; MPD the mean angle (weighted by magnitude) from the best-fit line. */
static void mpc_mpd_closed_form(void **state)
{
    (void)state;
    double mpc, mpd;
    const double complex real_shape[4] = {0.3, -1.2, 0.7, 2.0};
    double complex rotated[4];
    for (int j = 0; j < 4; j++)
        rotated[j] = real_shape[j] * cexp(I * 0.7);
    ema_modal_mpc_mpd(rotated, 4, &mpc, &mpd);
    assert_close(mpc, 1.0, 1e-12, 0);
    assert_close(mpd, 0.0, 0, 1e-6);
    /* (1, 0.5 i): scatter diag(1, 0.25): ((1 - 0.25) / 1.25)^2 = 0.36; MPD: the second DOF
     * is 90 degrees off the real axis, weight 0.5 of 1.5 */
    const double complex q[2] = {1, 0.5 * I};
    ema_modal_mpc_mpd(q, 2, &mpc, &mpd);
    assert_close(mpc, 0.36, 1e-12, 0);
    assert_close(mpd, 90.0 * 0.5 / 1.5, 1e-9, 0);
    /* (1, e^{i 30 deg}): MPC 0.75; the line at 15 degrees, both DOFs 15 degrees off */
    const double complex r[2] = {1, cexp(I * M_PI / 6)};
    ema_modal_mpc_mpd(r, 2, &mpc, &mpd);
    assert_close(mpc, 0.75, 1e-12, 0);
    assert_close(mpd, 15.0, 1e-9, 0);
    const double complex zero[2] = {0, 0};
    ema_modal_mpc_mpd(zero, 2, &mpc, &mpd);
    assert_true(isnan(mpc) && isnan(mpd));
}

/* A set that only defines the band and the exponential window of the diagram. */
static ema_frf_set *band_set(double tau_s)
{
    ema_frf_set *s = NULL;
    assert_int_equal(ema_frf_set_alloc(&s, 1201, 1, 0, NULL), EMA_OK);
    s->f0_hz = 0;
    s->df_hz = 0.25; /* 0..300 Hz */
    s->exp_window_tau_s = tau_s;
    return s;
}

static double complex pole(double f_hz, double zeta)
{
    double wn = TWO_PI * f_hz;
    return -zeta * wn + I * wn * sqrt(1 - zeta * zeta);
}

/* The diagram's frequencies and damping ratios are those of the structure: the window's 1/tau is
 * taken out of each pole, which itself stays as measured; poles near the band edges, unstable or
 * overdamped ones are left out. */
static void diagram_removes_the_window(void **state)
{
    (void)state;
    const double tau = 0.25;
    ema_frf_set *s = band_set(tau);
    ema_modal_config cfg = ema_modal_config_default();
    ema_diag_builder b = {0};
    assert_int_equal(ema_diag_begin(&b, "lsce", s, &cfg, 4, 1197, 0, NULL), EMA_OK);
    const double f[3] = {61.3, 144.9, 233.1}, z[3] = {0.004, 0.012, 0.031};
    double complex lam[7];
    for (int r = 0; r < 3; r++)
        lam[r] = pole(f[r], z[r]) - 1 / tau; /* as a windowed measurement gives it */
    lam[3] = pole(1.5, 0.01) - 1 / tau;    /* at the band edge (1 % of the band) */
    lam[4] = pole(100.0, -0.02);           /* unstable */
    lam[5] = pole(180.0, 0.4) - 1 / tau;   /* damping above max_damping 0.25 */
    lam[6] = conj(lam[1]);                 /* negative frequency */
    assert_int_equal(ema_diag_push_order(&b, s, &cfg, 2, lam, NULL, 7, NULL), EMA_OK);
    ema_stab_diagram *d = NULL;
    assert_int_equal(ema_diag_end(&b, &cfg, &d, NULL), EMA_OK);
    assert_int_equal(d->n_poles, 3);
    for (int r = 0; r < 3; r++) {
        assert_close(d->poles[r].frequency_hz, f[r], 1e-12, 0);
        assert_close(d->poles[r].damping_ratio, z[r], 1e-9, 0);
        assert_true(d->poles[r].lambda == lam[r]);
        assert_int_equal(d->poles[r].order, 2);
    }
    ema_stab_diagram_free(d);
    ema_frf_set_free(s);
}

/* Classes against the previous order: a pole 0.5 % off in frequency stays (tolerance 1 %), one
 * 2 % off is new; damping 3 % off (tolerance 5 %) stays, 10 % off is frequency-stable only; a
 * vector of MAC 0.5 with the previous one (minimum 0.98) is frequency- and damping-stable only. */
static void classes(void **state)
{
    (void)state;
    ema_frf_set *s = band_set(0);
    ema_modal_config cfg = ema_modal_config_default();
    ema_diag_builder b = {0};
    assert_int_equal(ema_diag_begin(&b, "lsce", s, &cfg, 4, 1197, 2, NULL), EMA_OK);
    const double f0[5] = {50, 90, 130, 170, 210}, z0 = 0.02;
    double complex lam[5], vec[10];
    for (int r = 0; r < 5; r++) {
        lam[r] = pole(f0[r], z0);
        vec[2 * r] = 1, vec[2 * r + 1] = 0.3 * I;
    }
    assert_int_equal(ema_diag_push_order(&b, s, &cfg, 2, lam, vec, 5, NULL), EMA_OK);
    lam[0] = pole(50 * 1.005, z0);
    lam[1] = pole(90 * 1.02, z0);
    lam[2] = pole(130, z0 * 1.03);
    lam[3] = pole(170, z0 * 1.10);
    lam[4] = pole(210, z0);
    vec[8] = 1, vec[9] = 1; /* MAC((1, 0.3 i), (1, 1)) = |1 - 0.3 i|^2 / (1.09 * 2) = 0.5 */
    assert_int_equal(ema_diag_push_order(&b, s, &cfg, 3, lam, vec, 5, NULL), EMA_OK);
    ema_stab_diagram *d = NULL;
    assert_int_equal(ema_diag_end(&b, &cfg, &d, NULL), EMA_OK);
    assert_int_equal(d->n_poles, 10);
    for (int r = 0; r < 5; r++)
        assert_int_equal(d->poles[r].cls, EMA_POLE_NEW); /* the first order has nothing before */
    const ema_pole *p = d->poles + 5;
    assert_int_equal(p[0].cls, EMA_POLE_STABLE);
    assert_int_equal(p[1].cls, EMA_POLE_NEW);
    assert_int_equal(p[2].cls, EMA_POLE_STABLE);
    assert_close(p[2].mac_prev, 1.0, 1e-12, 0);
    assert_int_equal(p[3].cls, EMA_POLE_FREQ);
    assert_int_equal(p[4].cls, EMA_POLE_FREQ_DAMP);
    assert_close(p[4].mac_prev, 0.5, 1e-12, 0);
    assert_string_equal(ema_pole_class_name(EMA_POLE_STABLE), "stable");
    assert_string_equal(ema_pole_class_name(EMA_POLE_FREQ_DAMP), "freq+damp");
    ema_stab_diagram_free(d);
    ema_frf_set_free(s);
}

/* Selection: a mode is a cluster of stable poles over enough orders; its pole is the median of
 * the cluster's poles. A pole seen at one order only is not a mode. */
static void selection(void **state)
{
    (void)state;
    ema_frf_set *s = band_set(0);
    ema_modal_config cfg = ema_modal_config_default();
    ema_diag_builder b = {0};
    assert_int_equal(ema_diag_begin(&b, "lsce", s, &cfg, 4, 1197, 1, NULL), EMA_OK);
    const double df[9] = {0, 1e-4, -1e-4, 2e-4, -2e-4, 3e-4, -3e-4, 4e-4, -4e-4};
    for (int o = 2; o <= 10; o++) {
        double complex lam[3], vec[3] = {1, 1, 1};
        int n = 0;
        lam[n++] = pole(77.7 * (1 + df[o - 2]), 0.015);
        lam[n++] = pole(199.1 * (1 - df[o - 2]), 0.021);
        if (o == 6)
            lam[n++] = pole(250.0, 0.05); /* once */
        assert_int_equal(ema_diag_push_order(&b, s, &cfg, o, lam, vec, (size_t)n, NULL), EMA_OK);
    }
    ema_stab_diagram *d = NULL;
    assert_int_equal(ema_diag_end(&b, &cfg, &d, NULL), EMA_OK);
    double complex *sel = NULL;
    size_t n = 0;
    assert_int_equal(ema_stab_select(d, NULL, &sel, &n, NULL), EMA_OK);
    assert_int_equal(n, 2);
    assert_close(cabs(sel[0]) / TWO_PI, 77.7, 1e-9, 0); /* the median of the symmetric spread */
    assert_close(cabs(sel[1]) / TWO_PI, 199.1, 1e-9, 0);
    assert_close(-creal(sel[0]) / cabs(sel[0]), 0.015, 1e-9, 0);
    free(sel);
    ema_stab_diagram_free(d);
    ema_frf_set_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(mac_closed_form),
        cmocka_unit_test(mpc_mpd_closed_form),
        cmocka_unit_test(diagram_removes_the_window),
        cmocka_unit_test(classes),
        cmocka_unit_test(selection),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
