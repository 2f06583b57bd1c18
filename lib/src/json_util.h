/* Private helpers to read JSON with jansson and report errors with a JSON path. */
#ifndef EMA_JSON_UTIL_H
#define EMA_JSON_UTIL_H

#include <jansson.h>
#include "ema/status.h"

/* Load a JSON file ("-" is stdin); on error the detail is "<path>: line L, column C: <what>". */
ema_status ema_json_load(const char *path, json_t **out, ema_error *err);

/* Required members of an object. `where` is the JSON path of obj ("" for the root, "points[2]").
 * Each fails with EMA_EFORMAT and a detail "<where>.<key>: expected ..." (without the file name;
 * the caller prefixes it). A missing key is "missing". */
ema_status ema_json_get_number(const json_t *obj, const char *where, const char *key, double *out,
                               ema_error *err);
ema_status ema_json_get_int(const json_t *obj, const char *where, const char *key, long long *out,
                            ema_error *err);
ema_status ema_json_get_string(const json_t *obj, const char *where, const char *key,
                               const char **out, ema_error *err);
ema_status ema_json_get_array(const json_t *obj, const char *where, const char *key,
                              json_t **out, ema_error *err);
ema_status ema_json_get_object(const json_t *obj, const char *where, const char *key,
                               json_t **out, ema_error *err);

/* Optional members: *present = 0 and EMA_OK when the key is absent; an error if it has the wrong
 * type. present may be NULL. */
ema_status ema_json_opt_number(const json_t *obj, const char *where, const char *key, double *out,
                               int *present, ema_error *err);
ema_status ema_json_opt_int(const json_t *obj, const char *where, const char *key, long long *out,
                            int *present, ema_error *err);
ema_status ema_json_opt_string(const json_t *obj, const char *where, const char *key,
                               const char **out, int *present, ema_error *err);

/* Write a JSON value to path atomically (see ema_outfile), indented by 2, real numbers with 15
 * significant digits. Fails with EMA_EINVAL if a real is NaN or Inf. */
ema_status ema_json_write(const char *path, json_t *root, ema_error *err);

#endif
