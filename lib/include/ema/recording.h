/* Multichannel recordings read through libsndfile (WAV, FLAC, W64, RF64, ...; integer or float). */
#ifndef EMA_RECORDING_H
#define EMA_RECORDING_H

#include <stddef.h>
#include "ema/status.h"

/* Samples of one recording, deinterleaved: channel c (0-based), frame k is data[k + c * n_frames].
 * Values as libsndfile gives them as double: integer formats normalised to [-1, 1), float formats
 * as stored. Owns data; ema_recording_free releases it. */
typedef struct ema_recording {
    size_t n_frames;     /* frames actually read */
    int n_channels;      /* >= 1 */
    double fs_hz;        /* sample rate, Hz */
    int is_float;        /* 1 for float/double sample formats (no defined full scale) */
    int bits;            /* bits per sample for integer formats, 0 otherwise */
    double *data;        /* n_frames * n_channels samples */
} ema_recording;

/* Read a whole recording. Never trusts the declared frame count: reads in chunks until the end.
 * Rejects files with no frames, non-finite samples (NaN/Inf, with channel and frame in the
 * detail), more than max_frames frames (0 = 2^28). Returns EMA_OK, EMA_EIO (cannot open),
 * EMA_EFORMAT (not a sound file libsndfile reads, empty, non-finite), EMA_ENOMEM. */
EMA_API ema_status ema_recording_read(const char *path, size_t max_frames, ema_recording **out,
                                      ema_error *err);

/* Same, from a file image in memory (libsndfile virtual I/O); name is used in messages.
 * buf is only read; the caller keeps it. */
EMA_API ema_status ema_recording_read_memory(const void *buf, size_t len, const char *name,
                                             size_t max_frames, ema_recording **out,
                                             ema_error *err);

/* Release a recording; NULL is a no-op. */
EMA_API void ema_recording_free(ema_recording *r);

#endif
