/* Hit detection and block checks on force signals made of half-sine pulses whose triggers,
 * peaks and extents are known in closed form; the double-hit level, overload and room checks
 * both ways (a threshold obeyed on each side). */
#include <string.h>

#include "ema_test.h"
#include "ema/hits.h"

#define FS 2048.0
#define NS 8192 /* 4 s */

/* Adds a half sine of peak a (N) and duration d (s) starting at t0 (s). */
static void add_pulse(double *f, double t0, double d, double a)
{
    for (size_t k = 0; k < NS; k++) {
        double t = (double)k / FS - t0;
        if (t > 0 && t < d)
            f[k] += a * sin(M_PI * t / d);
    }
}

/* First frame at or after t0 where the half sine of duration d reaches level (fraction of its
 * peak), from the closed form t = d asin(level) / pi. */
static size_t first_at(double t0, double d, double level)
{
    double t = t0 + d * asin(level) / M_PI;
    size_t k = (size_t)ceil(t * FS - 1e-9);
    return k;
}

static ema_processing defaults(void)
{
    ema_processing p;
    ema_processing_default(&p);
    return p;
}

/* Three hits of different strength: triggers at 10 % of the largest peak, peaks, pulse extents at
 * 2 % of each peak, blocks starting the pre-trigger time before the trigger. */
static void three_hits(void **state)
{
    (void)state;
    static double f[NS];
    memset(f, 0, sizeof f);
    const double t0[3] = {0.2013, 1.4021, 2.7007}, d = 0.0031, a[3] = {212.5, 480.0, 96.3};
    for (int h = 0; h < 3; h++)
        add_pulse(f, t0[h], d, a[h]);
    ema_processing p = defaults();
    ema_hit hits[8];
    size_t n = 0;
    ema_error err;
    assert_int_equal(ema_hits_find(f, NS, FS, &p, hits, 8, &n, &err), EMA_OK);
    assert_int_equal(n, 3);
    const double amax = 480.0;
    size_t pre = (size_t)llround(p.pretrigger_s * FS);
    for (int h = 0; h < 3; h++) {
        ema_hit *x = &hits[h];
        assert_int_equal(x->verdict, EMA_HIT_OK);
        assert_int_equal(x->trigger, first_at(t0[h], d, 0.1 * amax / a[h]));
        /* the peak: the frame nearest the half sine's middle (samples straddle it) */
        double tm = (t0[h] + d / 2) * FS;
        assert_true(fabs((double)x->peak - tm) <= 0.5 + 1e-9);
        assert_close(x->peak_n, f[x->peak], 0, 0);
        assert_int_equal(x->pulse_start, first_at(t0[h], d, 0.02 * fabs(x->peak_n) / a[h]));
        assert_int_equal(x->block_start, x->trigger - pre);
        assert_int_equal(x->lead_zeros, 0);
    }
    /* the largest block that fits every hit: the shortest room before the next hit (or the end) */
    size_t room[3] = {hits[1].block_start - hits[0].block_start,
                      hits[2].block_start - hits[1].block_start, NS - hits[2].block_start};
    size_t mb = room[0] < room[1] ? room[0] : room[1];
    mb = mb < room[2] ? mb : room[2];
    assert_int_equal(ema_hits_max_block(hits, 3, NS), mb);
    assert_int_equal(mb, 2459); /* 1.2008 s between the first two blocks */
}

/* A hit closer to the start than the pre-trigger time: the block starts at 0, the missing
 * frames are leading zeros. */
static void lead_zeros(void **state)
{
    (void)state;
    static double f[NS];
    memset(f, 0, sizeof f);
    add_pulse(f, 0.001, 0.003, 300.0);
    ema_processing p = defaults();
    p.pretrigger_s = 0.01;
    ema_hit hits[4];
    size_t n = 0;
    assert_int_equal(ema_hits_find(f, NS, FS, &p, hits, 4, &n, NULL), EMA_OK);
    assert_int_equal(n, 1);
    size_t pre = (size_t)llround(0.01 * FS);
    assert_int_equal(hits[0].block_start, 0);
    assert_int_equal(hits[0].lead_zeros, pre - hits[0].trigger);
}

/* Pulses closer than max(50 ms, 20 pulse lengths): one hit, rejected as a double hit. */
static void grouped_pulses_are_a_double_hit(void **state)
{
    (void)state;
    static double f[NS];
    memset(f, 0, sizeof f);
    add_pulse(f, 0.5, 0.002, 400.0);
    add_pulse(f, 0.53, 0.002, 250.0); /* 30 ms later */
    add_pulse(f, 2.0, 0.002, 380.0);
    ema_processing p = defaults();
    ema_hit hits[4];
    size_t n = 0;
    assert_int_equal(ema_hits_find(f, NS, FS, &p, hits, 4, &n, NULL), EMA_OK);
    assert_int_equal(n, 2);
    assert_int_equal(hits[0].verdict, EMA_HIT_DOUBLE);
    assert_non_null(strstr(hits[0].reason, "double hit"));
    assert_int_equal(hits[1].verdict, EMA_HIT_OK);
    /* no force at all */
    memset(f, 0, sizeof f);
    ema_error err;
    assert_int_equal(ema_hits_find(f, NS, FS, &p, hits, 4, &n, &err), EMA_ENODATA);
}

/* One hit and, 120 ms later inside its block, a second pulse of the given fraction of its peak
 * (below the trigger level of 10 %: not a hit of its own). */
static ema_hit checked(double fraction, double level, int bits, double scale)
{
    static double f[NS], x[NS];
    memset(f, 0, sizeof f);
    add_pulse(f, 0.3, 0.003, 0.5 * scale);
    if (fraction > 0)
        add_pulse(f, 0.42, 0.003, 0.5 * scale * fraction);
    for (size_t k = 0; k < NS; k++) /* a response well below full scale */
        x[k] = 0.2 * scale * exp(-(double)k / FS / 0.2) * sin(2 * M_PI * 97.0 * (double)k / FS);
    ema_processing p = defaults();
    p.double_hit_level = level;
    ema_hit hits[4];
    size_t n = 0;
    assert_int_equal(ema_hits_find(f, NS, FS, &p, hits, 4, &n, NULL), EMA_OK);
    assert_int_equal(n, 1);
    const double *ch[2] = {f, x};
    ema_hit_check_block(&hits[0], 4096, ch, 2, 0, NS, bits, FS, &p);
    return hits[0];
}

/* The double-hit level is obeyed on both sides: a second pulse at 8 % of the peak rejects the hit
 * at the default 5 % level, one at 3 % does not, and does at a 2 % level. */
static void double_hit_level_both_ways(void **state)
{
    (void)state;
    ema_hit h = checked(0.08, 0.05, 0, 1.0);
    assert_int_equal(h.verdict, EMA_HIT_DOUBLE);
    if (!strstr(h.reason, "ms after the first") || !strstr(h.reason, "% of its peak"))
        fail_msg("reason '%s'", h.reason);
    h = checked(0.03, 0.05, 0, 1.0);
    assert_int_equal(h.verdict, EMA_HIT_OK);
    h = checked(0.03, 0.02, 0, 1.0);
    assert_int_equal(h.verdict, EMA_HIT_DOUBLE);
    h = checked(0.0, 0.05, 0, 1.0);
    assert_int_equal(h.verdict, EMA_HIT_OK);
    assert_string_equal(h.reason, "");
}

/* Overload: a 16-bit sample within 2 LSB of full scale, or three samples equal to the block's
 * extreme above 256 LSB, rejects the hit; 4 LSB below full scale, or two equal samples, do not. */
static void overload_and_clipping(void **state)
{
    (void)state;
    ema_hit h = checked(0, 0.05, 16, 1.0); /* force peak 0.5, response 0.2 of full scale */
    assert_int_equal(h.verdict, EMA_HIT_OK);
    static double f[NS], x[NS];
    memset(f, 0, sizeof f);
    add_pulse(f, 0.3, 0.003, 0.5);
    for (size_t k = 0; k < NS; k++)
        x[k] = 0.1 * sin(2 * M_PI * 50.0 * (double)k / FS);
    size_t k0 = (size_t)(0.35 * FS);
    ema_processing p = defaults();
    ema_hit hits[2];
    size_t n = 0;
    assert_int_equal(ema_hits_find(f, NS, FS, &p, hits, 2, &n, NULL), EMA_OK);
    const double *ch[2] = {f, x};
    x[k0] = 32767.0 / 32768.0; /* the largest 16-bit value */
    ema_hit_check_block(&hits[0], 4096, ch, 2, 0, NS, 16, FS, &p);
    assert_int_equal(hits[0].verdict, EMA_HIT_OVERLOAD);
    assert_non_null(strstr(hits[0].reason, "channel 2 reaches full scale"));
    x[k0] = 32764.0 / 32768.0;
    hits[0].verdict = EMA_HIT_OK;
    hits[0].reason[0] = '\0';
    ema_hit_check_block(&hits[0], 4096, ch, 2, 0, NS, 16, FS, &p);
    assert_int_equal(hits[0].verdict, EMA_HIT_OK);
    /* a clipped response: three samples at its largest value */
    x[k0] = x[k0 + 40] = x[k0 + 80] = 0.4;
    hits[0].verdict = EMA_HIT_OK;
    hits[0].reason[0] = '\0';
    ema_hit_check_block(&hits[0], 4096, ch, 2, 0, NS, 16, FS, &p);
    assert_int_equal(hits[0].verdict, EMA_HIT_OVERLOAD);
    assert_non_null(strstr(hits[0].reason, "channel 2 clipped (3 samples"));
    x[k0 + 80] = 0.39; /* two samples at the extreme: not clipping */
    hits[0].verdict = EMA_HIT_OK;
    hits[0].reason[0] = '\0';
    ema_hit_check_block(&hits[0], 4096, ch, 2, 0, NS, 16, FS, &p);
    assert_int_equal(hits[0].verdict, EMA_HIT_OK);
}

/* A block that runs past the end of the recording. */
static void no_room(void **state)
{
    (void)state;
    static double f[NS];
    memset(f, 0, sizeof f);
    add_pulse(f, 3.5, 0.003, 100.0);
    ema_processing p = defaults();
    ema_hit hits[2];
    size_t n = 0;
    assert_int_equal(ema_hits_find(f, NS, FS, &p, hits, 2, &n, NULL), EMA_OK);
    const double *ch[1] = {f};
    ema_hit_check_block(&hits[0], 2048, ch, 1, 0, NS, 0, FS, &p);
    assert_int_equal(hits[0].verdict, EMA_HIT_NO_ROOM);
    assert_non_null(strstr(hits[0].reason, "runs past the end of the recording (4.000 s)"));
    /* the same block from an earlier hit fits */
    memset(f, 0, sizeof f);
    add_pulse(f, 1.5, 0.003, 100.0);
    assert_int_equal(ema_hits_find(f, NS, FS, &p, hits, 2, &n, NULL), EMA_OK);
    ema_hit_check_block(&hits[0], 2048, ch, 1, 0, NS, 0, FS, &p);
    assert_int_equal(hits[0].verdict, EMA_HIT_OK);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(three_hits),
        cmocka_unit_test(lead_zeros),
        cmocka_unit_test(grouped_pulses_are_a_double_hit),
        cmocka_unit_test(double_hit_level_both_ways),
        cmocka_unit_test(overload_and_clipping),
        cmocka_unit_test(no_room),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
