/* Private helpers shared by the library's modules. Not installed. */
#ifndef EMA_INTERNAL_H
#define EMA_INTERNAL_H

#include <stddef.h>
#include <stdarg.h>
#include "ema/status.h"

#if defined(__GNUC__)
#define EMA_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define EMA_PRINTF(a, b)
#endif

/* Set err (if not NULL) to status with a printf-style detail; returns status, so that
 * `return ema_fail(err, EMA_EINVAL, "fs_hz = %g: expected > 0", fs);` reads naturally. */
ema_status ema_fail(ema_error *err, ema_status status, const char *fmt, ...) EMA_PRINTF(3, 4);

/* Prefix the existing detail of err with "prefix: " (for example a file name). */
void ema_error_prefix(ema_error *err, const char *fmt, ...) EMA_PRINTF(2, 3);

/* Overflow-checked allocation of n elements of size sz (zeroed); NULL on overflow or failure. */
void *ema_calloc(size_t n, size_t sz);

/* Copy at most cap-1 bytes of src into dst and terminate it. */
void ema_strlcpy(char *dst, const char *src, size_t cap);

#endif
