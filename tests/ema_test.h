/* Shared helpers for the cmocka tests (Debian 12's cmocka 1.1.5 has no double comparison). */
#ifndef EMA_TEST_H
#define EMA_TEST_H

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <cmocka.h>

/* Fail unless |got - want| <= atol + rtol |want|; prints both values and the expression. */
#define assert_close(got, want, rtol, atol)                                                        \
    ema_test_assert_close((got), (want), (rtol), (atol), #got, __FILE__, __LINE__)

static inline void ema_test_assert_close(double got, double want, double rtol, double atol,
                                         const char *expr, const char *file, int line)
{
    double tol = atol + rtol * fabs(want);
    if (!(fabs(got - want) <= tol)) {
        print_error("%s = %.12g, expected %.12g (tolerance %.3g, off by %.3g)\n", expr, got, want,
                    tol, fabs(got - want));
        _fail(file, line);
    }
}

/* Path of a file under tests/data (from EMA_TEST_DATA, set by meson). Static buffer per call site
 * is not needed: writes into buf and returns it. */
static inline const char *ema_test_data(char *buf, size_t cap, const char *rel)
{
    const char *root = getenv("EMA_TEST_DATA");
    snprintf(buf, cap, "%s/%s", root ? root : "tests/data", rel);
    return buf;
}

/* A fresh temporary directory for a test (mkdtemp under $TMPDIR or /tmp). */
static inline const char *ema_test_tmpdir(char *buf, size_t cap)
{
    const char *t = getenv("TMPDIR");
    snprintf(buf, cap, "%s/ema-test-XXXXXX", t ? t : "/tmp");
    return mkdtemp(buf);
}

/* Deterministic pseudo-random numbers for tests (xorshift64*), uniform in [0, 1). */
static inline double ema_test_rand(uint64_t *state)
{
    uint64_t x = *state;
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    *state = x;
    return (double)((x * 2685821657736338717ULL) >> 11) * (1.0 / 9007199254740992.0);
}

/* Standard normal deviate (Box-Muller) from ema_test_rand. */
static inline double ema_test_randn(uint64_t *state)
{
    double u1 = ema_test_rand(state), u2 = ema_test_rand(state);
    if (u1 < 1e-300)
        u1 = 1e-300;
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

/* Median of v[0..n) (reorders v); NaN for n = 0. For claims over several noise seeds. */
static inline double ema_test_median(double *v, size_t n)
{
    for (size_t i = 1; i < n; i++)
        for (size_t j = i; j > 0 && v[j] < v[j - 1]; j--) {
            double t = v[j];
            v[j] = v[j - 1];
            v[j - 1] = t;
        }
    return n == 0 ? NAN : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

#endif
