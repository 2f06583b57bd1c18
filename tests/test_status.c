/* Every status code has its own message; error contexts carry details and prefixes. */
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

/* The fast E formatter against printf: same width and layout, same value to the last digit. */
static void format_e_matches_printf(void **state)
{
    (void)state;
    uint64_t rng = 0x243F6A8885A308D3ULL;
    const int fmts[3][2] = {{20, 12}, {13, 5}, {25, 16}};
    int differ = 0;
    for (int i = 0; i < 200000; i++) {
        double v;
        if (i < 8) {
            const double special[8] = {0.0, -0.0, 1.0, -1.0, 9.9999999999995, 1e-300, 5e299,
                                       0.1};
            v = special[i];
        } else {
            double mant = ema_test_rand(&rng) * 2 - 1;
            double ex = floor(ema_test_rand(&rng) * 80 - 40);
            v = mant * pow(10.0, ex);
        }
        for (int f = 0; f < 3; f++) {
            char a[64], b[64];
            int na = ema_format_e(a, sizeof a, v, fmts[f][0], fmts[f][1]);
            int nb = snprintf(b, sizeof b, "%*.*E", fmts[f][0], fmts[f][1], v);
            assert_int_equal(na, nb);
            if (strcmp(a, b) != 0) {
                differ++;
                /* only in the last digit, by one */
                double ulp = pow(10.0, floor(log10(fabs(v))) - fmts[f][1]);
                assert_true(fabs(strtod(a, NULL) - strtod(b, NULL)) <= 1.5 * ulp);
                assert_int_equal(strlen(a), strlen(b));
            }
        }
    }
    print_message("# %d of 600000 numbers differ from printf in the last digit\n", differ);
    assert_true(differ < 600);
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
