/* JSON reading with error paths, and atomic JSON writing. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "ema/io.h"
#include "internal.h"
#include "json_util.h"

ema_status ema_json_load(const char *path, json_t **out, ema_error *err)
{
    json_error_t je;
    *out = NULL;
    json_t *root;
    if (strcmp(path, "-") == 0) {
        root = json_loadf(stdin, JSON_REJECT_DUPLICATES, &je);
    } else {
        FILE *fp = fopen(path, "rb");
        if (!fp)
            return ema_fail(err, EMA_EIO, "%s: cannot open", path);
        root = json_loadf(fp, JSON_REJECT_DUPLICATES, &je);
        fclose(fp);
    }
    if (!root)
        return ema_fail(err, EMA_EFORMAT, "%s: line %d, column %d: %s", path, je.line, je.column,
                        je.text);
    if (!json_is_object(root)) {
        json_decref(root);
        return ema_fail(err, EMA_EFORMAT, "%s: expected a JSON object at the top level", path);
    }
    *out = root;
    return EMA_OK;
}

static const char *dot(const char *where)
{
    return where && where[0] ? "." : "";
}

static ema_status missing(const char *where, const char *key, const char *what, ema_error *err)
{
    return ema_fail(err, EMA_EFORMAT, "%s%s%s: missing (expected %s)", where ? where : "",
                    dot(where), key, what);
}

static ema_status wrong(const char *where, const char *key, const char *what, ema_error *err)
{
    return ema_fail(err, EMA_EFORMAT, "%s%s%s: expected %s", where ? where : "", dot(where), key,
                    what);
}

ema_status ema_json_opt_number(const json_t *obj, const char *where, const char *key, double *out,
                               int *present, ema_error *err)
{
    json_t *v = json_object_get(obj, key);
    if (present)
        *present = v != NULL;
    if (!v)
        return EMA_OK;
    if (!json_is_number(v))
        return wrong(where, key, "a number", err);
    double x = json_number_value(v);
    if (!isfinite(x))
        return wrong(where, key, "a finite number", err);
    *out = x;
    return EMA_OK;
}

ema_status ema_json_get_number(const json_t *obj, const char *where, const char *key, double *out,
                               ema_error *err)
{
    int present;
    ema_status st = ema_json_opt_number(obj, where, key, out, &present, err);
    if (st == EMA_OK && !present)
        return missing(where, key, "a number", err);
    return st;
}

ema_status ema_json_opt_int(const json_t *obj, const char *where, const char *key, long long *out,
                            int *present, ema_error *err)
{
    json_t *v = json_object_get(obj, key);
    if (present)
        *present = v != NULL;
    if (!v)
        return EMA_OK;
    if (json_is_integer(v)) {
        *out = json_integer_value(v);
        return EMA_OK;
    }
    if (json_is_real(v)) {
        double x = json_real_value(v);
        if (isfinite(x) && x == floor(x) && fabs(x) < 9e15) {
            *out = (long long)x;
            return EMA_OK;
        }
    }
    return wrong(where, key, "an integer", err);
}

ema_status ema_json_get_int(const json_t *obj, const char *where, const char *key, long long *out,
                            ema_error *err)
{
    int present;
    ema_status st = ema_json_opt_int(obj, where, key, out, &present, err);
    if (st == EMA_OK && !present)
        return missing(where, key, "an integer", err);
    return st;
}

ema_status ema_json_opt_string(const json_t *obj, const char *where, const char *key,
                               const char **out, int *present, ema_error *err)
{
    json_t *v = json_object_get(obj, key);
    if (present)
        *present = v != NULL;
    if (!v)
        return EMA_OK;
    if (!json_is_string(v))
        return wrong(where, key, "a string", err);
    *out = json_string_value(v);
    return EMA_OK;
}

ema_status ema_json_get_string(const json_t *obj, const char *where, const char *key,
                               const char **out, ema_error *err)
{
    int present;
    ema_status st = ema_json_opt_string(obj, where, key, out, &present, err);
    if (st == EMA_OK && !present)
        return missing(where, key, "a string", err);
    return st;
}

ema_status ema_json_get_array(const json_t *obj, const char *where, const char *key, json_t **out,
                              ema_error *err)
{
    json_t *v = json_object_get(obj, key);
    if (!v)
        return missing(where, key, "an array", err);
    if (!json_is_array(v))
        return wrong(where, key, "an array", err);
    *out = v;
    return EMA_OK;
}

ema_status ema_json_get_object(const json_t *obj, const char *where, const char *key, json_t **out,
                               ema_error *err)
{
    json_t *v = json_object_get(obj, key);
    if (!v)
        return missing(where, key, "an object", err);
    if (!json_is_object(v))
        return wrong(where, key, "an object", err);
    *out = v;
    return EMA_OK;
}

static int has_non_finite(const json_t *v)
{
    size_t i;
    const char *k;
    json_t *x;
    if (json_is_real(v))
        return !isfinite(json_real_value(v));
    if (json_is_array(v)) {
        json_array_foreach(v, i, x) if (has_non_finite(x)) return 1;
    } else if (json_is_object(v)) {
        json_object_foreach((json_t *)v, k, x) if (has_non_finite(x)) return 1;
    }
    return 0;
}

ema_status ema_json_write(const char *path, json_t *root, ema_error *err)
{
    if (has_non_finite(root))
        return ema_fail(err, EMA_EINVAL, "%s: refusing to write NaN or Inf", path);
    ema_outfile of;
    ema_status st = ema_outfile_open(&of, path, err);
    if (st)
        return st;
    if (json_dumpf(root, of.fp, JSON_INDENT(2) | JSON_REAL_PRECISION(15) | JSON_PRESERVE_ORDER) !=
            0 ||
        fputc('\n', of.fp) == EOF) {
        ema_outfile_abort(&of);
        return ema_fail(err, EMA_EIO, "%s: write failed", path);
    }
    return ema_outfile_commit(&of, err);
}
