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

/* Format v like printf("%*.*E", width, prec, v) into buf (cap >= width + 1 and >= prec + 9),
 * without the locale machinery, for the fixed-width numbers of UFF files: the same text as printf
 * (C locale, default rounding mode) for every v, the nearest decimal of the binary value. Values
 * too close to a rounding tie for the fast path to decide, non-finite values, |v| outside
 * [1e-280, 1e280] and precisions above 14 are formatted by printf itself. Returns the number of
 * characters written. */
int ema_format_e(char *buf, size_t cap, double v, int width, int prec);

/* v[0 .. n) formatted one after the other as by ema_format_e, without separators or a final
 * NUL, into buf (room for n * max(width, prec + 8) + 1 characters). Returns the characters
 * written. */
size_t ema_format_e_row(char *buf, const double *v, size_t n, int width, int prec);

/* v[0 .. n) as by ema_format_e with width 20 and precision 12 (the UFF double layout), per_line
 * numbers to a line, every line ended by '\n' (the last one too), into buf (room for 21 n + 1
 * characters). Returns the characters written. */
size_t ema_format_e20_lines(char *buf, const double *v, size_t n, size_t per_line);

#endif
