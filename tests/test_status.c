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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(every_status_has_a_distinct_message),
        cmocka_unit_test(detail_and_prefix),
        cmocka_unit_test(outfile_commit_and_abort),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
