/* The JSON helpers every reader and writer uses (lib/src/json.c): types, integers given as reals,
 * missing members, duplicate keys, the position of a syntax error, and the atomic writer's
 * precision. */
#include <string.h>

#include "ema_test.h"
#include "json_util.h"

static char dir[256];

static int setup(void **state)
{
    (void)state;
    return ema_test_tmpdir(dir, sizeof dir) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd) == 0 ? 0 : -1;
}

static const char *write_text(const char *name, const char *text)
{
    static char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *fp = fopen(path, "w");
    assert_non_null(fp);
    fputs(text, fp);
    fclose(fp);
    return path;
}

static json_t *parse(const char *text)
{
    json_error_t je;
    json_t *v = json_loads(text, 0, &je);
    assert_non_null(v);
    return v;
}

/* Integers: JSON integers, and reals with an integral value (3.0, -2e3); never 1.5 or a string. */
static void integers(void **state)
{
    (void)state;
    json_t *o = parse("{\"a\": 7, \"b\": 3.0, \"c\": -2e3, \"d\": 1.5, \"e\": \"3\", "
                      "\"f\": 1e300, \"g\": 2.0000001}");
    long long v = 0;
    ema_error err;
    assert_int_equal(ema_json_get_int(o, "x", "a", &v, &err), EMA_OK);
    assert_int_equal(v, 7);
    assert_int_equal(ema_json_get_int(o, "x", "b", &v, &err), EMA_OK);
    assert_int_equal(v, 3);
    assert_int_equal(ema_json_get_int(o, "x", "c", &v, &err), EMA_OK);
    assert_int_equal(v, -2000);
    static const char *const bad[] = {"d", "e", "f", "g"};
    for (int i = 0; i < 4; i++) {
        v = 12345;
        assert_int_equal(ema_json_get_int(o, "x", bad[i], &v, &err), EMA_EFORMAT);
        char want[64];
        snprintf(want, sizeof want, "x.%s: expected an integer", bad[i]);
        assert_string_equal(err.detail, want);
        assert_int_equal(v, 12345); /* untouched */
    }
    assert_int_equal(ema_json_get_int(o, "", "z", &v, &err), EMA_EFORMAT);
    assert_string_equal(err.detail, "z: missing (expected an integer)");
    int present = 1;
    assert_int_equal(ema_json_opt_int(o, "x", "z", &v, &present, &err), EMA_OK);
    assert_int_equal(present, 0);
    json_decref(o);
}

/* Numbers, strings, arrays and objects: the type is checked, the path is in the message. */
static void types_and_paths(void **state)
{
    (void)state;
    json_t *o = parse("{\"n\": 2.385, \"s\": \"text\", \"a\": [1], \"o\": {}, \"i\": 4}");
    double x = 0;
    const char *s = NULL;
    json_t *j = NULL;
    ema_error err;
    assert_int_equal(ema_json_get_number(o, "p[2]", "n", &x, &err), EMA_OK);
    assert_close(x, 2.385, 0, 0);
    assert_int_equal(ema_json_get_number(o, "p[2]", "i", &x, &err), EMA_OK); /* an integer too */
    assert_close(x, 4, 0, 0);
    assert_int_equal(ema_json_get_number(o, "p[2]", "s", &x, &err), EMA_EFORMAT);
    assert_string_equal(err.detail, "p[2].s: expected a number");
    assert_int_equal(ema_json_get_string(o, "p[2]", "s", &s, &err), EMA_OK);
    assert_string_equal(s, "text");
    assert_int_equal(ema_json_get_string(o, "p[2]", "n", &s, &err), EMA_EFORMAT);
    assert_string_equal(err.detail, "p[2].n: expected a string");
    assert_int_equal(ema_json_get_array(o, "", "a", &j, &err), EMA_OK);
    assert_int_equal(ema_json_get_array(o, "", "o", &j, &err), EMA_EFORMAT);
    assert_string_equal(err.detail, "o: expected an array");
    assert_int_equal(ema_json_get_object(o, "", "o", &j, &err), EMA_OK);
    assert_int_equal(ema_json_get_object(o, "", "q", &j, &err), EMA_EFORMAT);
    assert_string_equal(err.detail, "q: missing (expected an object)");
    json_decref(o);
}

/* Loading: a syntax error names the file, line and column; duplicate keys and a top level that is
 * not an object are refused. */
static void loading(void **state)
{
    (void)state;
    json_t *root = NULL;
    ema_error err;
    const char *p = write_text("ok.json", "{\"a\": 1}\n");
    assert_int_equal(ema_json_load(p, &root, &err), EMA_OK);
    assert_non_null(root);
    json_decref(root);
    p = write_text("syntax.json", "{\"a\": 1,\n \"b\": [1, 2,\n  ]\n}\n");
    root = (json_t *)1;
    assert_int_equal(ema_json_load(p, &root, &err), EMA_EFORMAT);
    assert_null(root);
    assert_non_null(strstr(err.detail, "syntax.json: line 3, column 3:"));
    p = write_text("dup.json", "{\"a\": 1, \"a\": 2}\n");
    assert_int_equal(ema_json_load(p, &root, &err), EMA_EFORMAT);
    assert_non_null(strstr(err.detail, "duplicate"));
    p = write_text("array.json", "[1, 2]\n");
    assert_int_equal(ema_json_load(p, &root, &err), EMA_EFORMAT);
    assert_non_null(strstr(err.detail, "array.json: expected a JSON object at the top level"));
    char missing[512];
    snprintf(missing, sizeof missing, "%s/none.json", dir);
    assert_int_equal(ema_json_load(missing, &root, &err), EMA_EIO);
    assert_non_null(strstr(err.detail, "none.json: cannot open"));
}

/* Writing: 15 significant digits, reloaded equal to that precision; nothing left on failure. */
static void writing(void **state)
{
    (void)state;
    char path[512];
    snprintf(path, sizeof path, "%s/w.json", dir);
    json_t *o = json_object();
    const double v[] = {0.12345678901234567, 6.02214076e23, -1.602176634e-19, 164241.0};
    json_t *a = json_array();
    for (int i = 0; i < 4; i++)
        json_array_append_new(a, json_real(v[i]));
    json_object_set_new(o, "v", a);
    ema_error err;
    assert_int_equal(ema_json_write(path, o, &err), EMA_OK);
    json_decref(o);
    json_t *back = NULL;
    assert_int_equal(ema_json_load(path, &back, &err), EMA_OK);
    json_t *b = json_object_get(back, "v");
    assert_int_equal(json_array_size(b), 4);
    for (int i = 0; i < 4; i++)
        assert_close(json_number_value(json_array_get(b, (size_t)i)), v[i], 1e-14, 0);
    json_decref(back);
    /* an impossible path: an error, no temporary file */
    char bad[600];
    snprintf(bad, sizeof bad, "%s/no/such/dir/w.json", dir);
    o = json_object();
    assert_int_equal(ema_json_write(bad, o, &err), EMA_EIO);
    json_decref(o);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(integers),
        cmocka_unit_test(types_and_paths),
        cmocka_unit_test(loading),
        cmocka_unit_test(writing),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
