/* Status codes and error details shared by every ema call. */
#ifndef EMA_STATUS_H
#define EMA_STATUS_H

#ifdef __cplusplus
extern "C" {
#endif

#if defined(__GNUC__)
#define EMA_API __attribute__((visibility("default")))
#else
#define EMA_API
#endif

/* Result of every fallible call. EMA_OK is 0; every other value is an error. */
typedef enum ema_status {
    EMA_OK = 0,
    EMA_EINVAL,      /* an argument or parameter is out of its documented range */
    EMA_EDIM,        /* sizes that must agree do not */
    EMA_ENOMEM,      /* an allocation failed or a declared size is beyond the limits */
    EMA_EIO,         /* a file could not be opened, read or written */
    EMA_EFORMAT,     /* a file's content does not follow its format */
    EMA_ENOCONV,     /* an iterative or eigenvalue computation did not converge */
    EMA_ESINGULAR,   /* a system is singular or too ill-conditioned to solve */
    EMA_ENODATA,     /* nothing usable: no hit, no stable pole, no usable mode */
    EMA_EINTERNAL,   /* a bug in ema (for example a LAPACK argument error) */
    EMA_STATUS_COUNT
} ema_status;

/* Short English text for a status; never NULL (unknown codes give "unknown status"). */
EMA_API const char *ema_strerror(ema_status status);

/* Call context for fallible functions: receives the status and a one-line detail that says where
 * ("T01.wav: channel 2, sample 4410: NaN"). Functions take an `ema_error *err` as their last
 * argument; NULL is allowed and discards the detail. Not shared between threads. */
typedef struct ema_error {
    ema_status status;
    char detail[512];
} ema_error;

/* Reset an error context to EMA_OK with an empty detail. err may be NULL. */
EMA_API void ema_error_clear(ema_error *err);

/* The detail of err, or "" if err is NULL. */
EMA_API const char *ema_error_detail(const ema_error *err);

/* Library version string, "MAJOR.MINOR.PATCH". */
EMA_API const char *ema_version(void);

#ifdef __cplusplus
}
#endif
#endif
