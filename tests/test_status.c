/* Every status code has its own message; error contexts carry details and prefixes. */
#include <float.h>
#include <string.h>
#include "ema_test.h"
#include "ema.h"
#include "internal.h"

static void every_status_has_a_distinct_message(void **state)
{
    (void)state;
    for (int i = 0; i < EMA_STATUS_COUNT; i++) {
        const char *a = ema_strerror((ema_status)i);
        assert_non_null(a);
        assert_true(strlen(a) > 3);
        assert_string_not_equal(a, "unknown status");
        for (int j = 0; j < i; j++)
            assert_string_not_equal(a, ema_strerror((ema_status)j));
    }
    assert_string_equal(ema_strerror((ema_status)EMA_STATUS_COUNT), "unknown status");
    assert_string_equal(ema_strerror((ema_status)-1), "unknown status");
}

/* Each message says what its status means (status.h): a shifted or swapped table fails here. */
static void each_message_says_what_its_status_means(void **state)
{
    (void)state;
    static const struct {
        ema_status st;
        const char *word;
    } want[] = {{EMA_OK, "success"},           {EMA_EINVAL, "invalid"},
                {EMA_EDIM, "dimension"},       {EMA_ENOMEM, "memory"},
                {EMA_EIO, "input/output"},     {EMA_EFORMAT, "malformed"},
                {EMA_ENOCONV, "convergence"},  {EMA_ESINGULAR, "singular"},
                {EMA_ENODATA, "no usable data"}, {EMA_EINTERNAL, "internal"}};
    assert_int_equal(sizeof want / sizeof want[0], EMA_STATUS_COUNT);
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++)
        if (!strstr(ema_strerror(want[i].st), want[i].word))
            fail_msg("ema_strerror(%d) = '%s', expected it to say '%s'", (int)want[i].st,
                     ema_strerror(want[i].st), want[i].word);
}

static void detail_and_prefix(void **state)
{
    (void)state;
    ema_error err;
    ema_error_clear(&err);
    assert_int_equal(ema_fail(&err, EMA_EFORMAT, "line %d: expected %s", 12, "6 fields"),
                     EMA_EFORMAT);
    assert_int_equal(err.status, EMA_EFORMAT);
    ema_error_prefix(&err, "%s", "a.uff");
    assert_string_equal(ema_error_detail(&err), "a.uff: line 12: expected 6 fields");
    assert_int_equal(ema_fail(NULL, EMA_EIO, "ignored"), EMA_EIO);
    assert_string_equal(ema_error_detail(NULL), "");
}

static void outfile_commit_and_abort(void **state)
{
    (void)state;
    char dir[256], path[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/out.txt", dir);
    ema_outfile of;
    assert_int_equal(ema_outfile_open(&of, path, NULL), EMA_OK);
    fputs("half", of.fp);
    ema_outfile_abort(&of);
    FILE *fp = fopen(path, "r");
    assert_null(fp);
    assert_null(fopen(of.tmp_path[0] ? of.tmp_path : path, "r"));
    assert_int_equal(ema_outfile_open(&of, path, NULL), EMA_OK);
    fputs("whole", of.fp);
    assert_int_equal(ema_outfile_commit(&of, NULL), EMA_OK);
    fp = fopen(path, "r");
    assert_non_null(fp);
    char buf[16] = {0};
    assert_non_null(fgets(buf, sizeof buf, fp));
    fclose(fp);
    assert_string_equal(buf, "whole");
    remove(path);
    remove(dir);
    ema_error err;
    assert_int_equal(ema_outfile_open(&of, "/nonexistent-dir/x", &err), EMA_EIO);
    assert_non_null(strstr(err.detail, "/nonexistent-dir/x"));
}

/* ema_format_e(v) and printf's "%*.*E" of v: the same text, or the test fails with both. */
static int same_as_printf(double v, int width, int prec)
{
    static int shown;
    char a[96], b[96];
    int na = ema_format_e(a, sizeof a, v, width, prec);
    int nb = snprintf(b, sizeof b, "%*.*E", width, prec, v);
    char row[96];
    size_t nr = ema_format_e_row(row, &v, 1, width, prec);
    row[nr] = '\0';
    if (na != nb || strcmp(a, b) != 0 || strcmp(row, b) != 0) {
        if (shown++ < 20)
            print_error("%a (%.17g) as %%%d.%dE: \"%s\" (in a row \"%s\"), printf \"%s\"\n", v, v,
                        width, prec, a, row, b);
        return 0;
    }
    return 1;
}

static double from_bits(uint64_t u)
{
    double v;
    memcpy(&v, &u, sizeof v);
    return v;
}

/* The fast E formatter against printf, to the character: random values over every decade, random
 * bit patterns (NaN, infinities and subnormals among them), powers of ten and their neighbours
 * (where the exponent changes), exact rounding ties and the doubles next to them, values that
 * round up into the next exponent, zeros of both signs, the ends of the double range. */
static void format_e_matches_printf(void **state)
{
    (void)state;
    uint64_t rng = 0x243F6A8885A308D3ULL;
    const int fmts[][2] = {{20, 12}, {13, 5}, {25, 16}, {1, 0}, {12, 3}, {22, 14}, {0, 9}};
    const size_t nf = sizeof fmts / sizeof fmts[0];
    size_t n = 0, bad = 0;
#define CHECK(v, f) (n++, bad += !same_as_printf((v), fmts[f][0], fmts[f][1]))
    const double special[] = {0.0, -0.0, 1.0, -1.0, 0.1, 0.5, 1.5, 2.5, 9.5, 0.25, 0.125,
                              9.9999999999995e-1, -9.9999999999995e-1, 9.99999999999949e-1,
                              9.9999999999995, 9.999995, 9.9999949999999, 99999.95, 0.999995,
                              1.0000000000005, 1.23456789012345e-5, 5e299, 1e-300, 1e-280,
                              1e280, DBL_MIN, -DBL_MIN, DBL_MAX, -DBL_MAX, DBL_TRUE_MIN,
                              DBL_EPSILON, INFINITY, -INFINITY, NAN, 4503599627370495.5,
                              9007199254740993.0, 123456789012.5, 1234567.25};
    for (size_t i = 0; i < sizeof special / sizeof special[0]; i++)
        for (size_t f = 0; f < nf; f++) {
            CHECK(special[i], f);
            CHECK(nextafter(special[i], INFINITY), f);
            CHECK(nextafter(special[i], -INFINITY), f);
        }
    /* powers of ten and their neighbours, every exponent */
    for (int e = -323; e <= 308; e++) {
        double p = pow(10.0, e);
        for (size_t f = 0; f < nf; f++) {
            CHECK(p, f);
            CHECK(nextafter(p, 0.0), f);
            CHECK(-nextafter(p, INFINITY), f);
        }
    }
    /* exact ties at the rounding digit: m + 1/2 for integers m of prec + 1 digits, in every
     * binary scale that keeps them exact, and the doubles on either side */
    for (size_t f = 0; f < nf; f++) {
        int prec = fmts[f][1];
        if (prec > 14)
            continue;
        for (int i = 0; i < 3000; i++) {
            double lo = pow(10.0, prec), m = floor(lo + ema_test_rand(&rng) * 9.0 * lo);
            double t = (m + 0.5) * ldexp(1.0, (int)(ema_test_rand(&rng) * 40) - 20);
            /* scaled by a power of two the tie moves off the digit, unless by 1: both kinds */
            double v = i % 2 ? m + 0.5 : t;
            CHECK(v, f);
            CHECK(nextafter(v, 0.0), f);
            CHECK(nextafter(v, INFINITY), f);
            CHECK(-v, f);
        }
    }
    /* near ties after a scaling by 10^k, up to k = 22 (the scaled value is rounded, so the
     * exact comparison decides; the products are up to 107 bits) */
    for (size_t f = 0; f < 2; f++) {
        int prec = fmts[f][1];
        for (int i = 0; i < 40000; i++) {
            double lo = pow(10.0, prec), m = floor(lo + ema_test_rand(&rng) * 9.0 * lo);
            int j = (int)(ema_test_rand(&rng) * 23);
            double v = (m + 0.5) / pow(10.0, j);
            CHECK(v, f);
            CHECK(nextafter(v, 0.0), f);
            CHECK(nextafter(v, INFINITY), f);
        }
    }
    /* random mantissas over every decade of the double range (subnormals included) */
    for (int i = 0; i < 60000; i++) {
        double mant = ema_test_rand(&rng) * 2 - 1;
        double ex = floor(ema_test_rand(&rng) * 640 - 324);
        double v = mant * pow(10.0, ex);
        for (size_t f = 0; f < nf; f++)
            CHECK(v, f);
    }
    /* the decades of FRF values, where most numbers of a UFF file are */
    for (int i = 0; i < 120000; i++) {
        double v = (ema_test_rand(&rng) * 2 - 1) * pow(10.0, floor(ema_test_rand(&rng) * 24 - 12));
        CHECK(v, 0);
        CHECK(v, 1);
    }
    /* random bit patterns */
    for (int i = 0; i < 30000; i++) {
        uint64_t u = (uint64_t)(ema_test_rand(&rng) * 4294967296.0) << 32 |
                     (uint64_t)(ema_test_rand(&rng) * 4294967296.0);
        for (size_t f = 0; f < nf; f++)
            CHECK(from_bits(u), f);
    }
#undef CHECK
    print_message("# %zu numbers formatted, %zu differ from printf\n", n, bad);
    assert_int_equal(bad, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(every_status_has_a_distinct_message),
        cmocka_unit_test(each_message_says_what_its_status_means),
        cmocka_unit_test(detail_and_prefix),
        cmocka_unit_test(outfile_commit_and_abort),
        cmocka_unit_test(format_e_matches_printf),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
