/* Status texts and error contexts. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <stdint.h>

#include "internal.h"

#ifndef EMA_VERSION_STRING
#define EMA_VERSION_STRING "0.1.0"
#endif

static const char *const status_text[EMA_STATUS_COUNT] = {
    [EMA_OK] = "success",
    [EMA_EINVAL] = "invalid argument",
    [EMA_EDIM] = "dimension mismatch",
    [EMA_ENOMEM] = "out of memory or size beyond limits",
    [EMA_EIO] = "input/output error",
    [EMA_EFORMAT] = "malformed input",
    [EMA_ENOCONV] = "no convergence",
    [EMA_ESINGULAR] = "singular or ill-conditioned system",
    [EMA_ENODATA] = "no usable data",
    [EMA_EINTERNAL] = "internal error",
};

const char *ema_strerror(ema_status status)
{
    if ((int)status < 0 || status >= EMA_STATUS_COUNT || !status_text[status])
        return "unknown status";
    return status_text[status];
}

void ema_error_clear(ema_error *err)
{
    if (!err)
        return;
    err->status = EMA_OK;
    err->detail[0] = '\0';
}

const char *ema_error_detail(const ema_error *err)
{
    return err ? err->detail : "";
}

const char *ema_version(void)
{
    return EMA_VERSION_STRING;
}

ema_status ema_fail(ema_error *err, ema_status status, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        err->status = status;
        vsnprintf(err->detail, sizeof err->detail, fmt, ap);
        va_end(ap);
    }
    return status;
}

void ema_error_prefix(ema_error *err, const char *fmt, ...)
{
    if (!err)
        return;
    char head[256], old[sizeof err->detail];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(head, sizeof head, fmt, ap);
    va_end(ap);
    memcpy(old, err->detail, sizeof old);
    if (old[0])
        snprintf(err->detail, sizeof err->detail, "%s: %s", head, old);
    else
        snprintf(err->detail, sizeof err->detail, "%s", head);
}

void *ema_calloc(size_t n, size_t sz)
{
    if (sz && n > SIZE_MAX / sz)
        return NULL;
    return calloc(n ? n : 1, sz ? sz : 1);
}

void ema_strlcpy(char *dst, const char *src, size_t cap)
{
    if (!cap)
        return;
    size_t n = src ? strlen(src) : 0;
    if (n >= cap)
        n = cap - 1;
    if (n)
        memcpy(dst, src, n);
    dst[n] = '\0';
}
