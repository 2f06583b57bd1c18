/* Force and exponential windows against their closed forms, and the exponential window's added
 * damping against the pole shift of a windowed decay. */
#include <complex.h>
#include <string.h>

#include "ema_test.h"
#include "ema/window.h"

/* 1 on [0, flat), 0.5 (1 + cos(pi (j + 1) / (taper + 1))) at flat + j, 0 after. */
static void force_window_closed_form(void **state)
{
    (void)state;
    enum { N = 64 };
    double w[N];
    static const size_t cases[][2] = {{10, 7}, {0, 5}, {13, 0}, {60, 9}, {64, 3}, {1, 1}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        size_t flat = cases[c][0], taper = cases[c][1];
        for (size_t k = 0; k < N; k++)
            w[k] = -1;
        ema_window_force(w, N, flat, taper);
        for (size_t k = 0; k < N; k++) {
            double want = k < flat           ? 1.0
                          : k < flat + taper ? 0.5 * (1 + cos(M_PI * (double)(k - flat + 1) /
                                                               (double)(taper + 1)))
                                             : 0.0;
            if (fabs(w[k] - want) > 1e-15)
                fail_msg("flat %zu, taper %zu: w[%zu] = %.17g, expected %.17g", flat, taper, k,
                         w[k], want);
        }
    }
    /* the taper falls strictly from 1 to 0, never reaching either end */
    ema_window_force(w, N, 10, 7);
    assert_true(w[9] == 1.0 && w[10] < 1.0 && w[16] > 0.0 && w[17] == 0.0);
    for (size_t k = 10; k < 17; k++)
        assert_true(w[k] > w[k + 1]);
}

/* w_k = exp(-k dt / tau); tau = 0 is no window; the time constant that ends at a given value */
static void exponential_window_closed_form(void **state)
{
    (void)state;
    enum { N = 4096 };
    static double w[N];
    const double fs = 2048, dt = 1 / fs, dur = N * dt;
    const double tau = ema_window_exp_tau(dur, 0.01);
    assert_close(tau, dur / log(100.0), 1e-15, 0);
    ema_window_exponential(w, N, dt, tau);
    assert_close(w[0], 1.0, 0, 0);
    for (size_t k = 0; k < N; k += 97)
        assert_close(w[k], exp(-(double)k * dt / tau), 1e-14, 0);
    assert_close(w[N - 1] * exp(-dt / tau), 0.01, 1e-12, 0); /* the value one step after the end */
    ema_window_exponential(w, N, dt, 0.0);
    for (size_t k = 0; k < N; k++)
        assert_true(w[k] == 1.0);
    assert_true(ema_window_exp_tau(dur, 1.0) == 0.0);
    assert_true(ema_window_exp_tau(dur, 0.0) == 0.0);
    assert_true(ema_window_exp_tau(dur, 1.5) == 0.0);
    assert_true(ema_window_exp_tau(0.0, 0.5) == 0.0);
}

/* A mode e^{lambda t} windowed by e^{-t/tau} decays as e^{(lambda - 1/tau) t}: its damping ratio
 * rises by 1/(tau omega_n) (to first order for light damping), as ema_window_exp_damping says. */
static void added_damping_is_the_pole_shift(void **state)
{
    (void)state;
    const double f = 87.3, zeta = 0.011, tau = 0.2285;
    const double wn = 2 * M_PI * f;
    double complex lam = -zeta * wn + I * wn * sqrt(1 - zeta * zeta);
    double complex lw = lam - 1 / tau;
    double zeta_w = -creal(lw) / cabs(lw);
    double added = ema_window_exp_damping(tau, f);
    assert_close(added, 1 / (tau * wn), 1e-15, 0);
    assert_close(zeta_w - zeta, added, 2e-3, 0); /* first order in zeta */
    assert_true(ema_window_exp_damping(0.0, f) == 0.0);
    assert_true(ema_window_exp_damping(tau, 0.0) == 0.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(force_window_closed_form),
        cmocka_unit_test(exponential_window_closed_form),
        cmocka_unit_test(added_damping_is_the_pole_shift),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
