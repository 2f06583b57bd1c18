/* Finding hammer hits in a force signal and checking each hit's block. */
#ifndef EMA_HITS_H
#define EMA_HITS_H

#include <stddef.h>
#include "ema/status.h"
#include "ema/campaign.h"

/* Why a hit was rejected (EMA_HIT_OK when accepted). */
typedef enum ema_hit_verdict {
    EMA_HIT_OK = 0,
    EMA_HIT_DOUBLE,          /* a second pulse inside the block */
    EMA_HIT_OVERLOAD,        /* a channel clipped or at full scale inside the block */
    EMA_HIT_PULSE_TOO_LONG,  /* the force spectrum falls too far inside the band */
    EMA_HIT_NOT_DECAYED,     /* a response has not decayed by the block end */
    EMA_HIT_NO_ROOM,         /* the block runs past the end of the recording or into the next hit */
    EMA_HIT_NOT_AT_REST      /* a response still moves (from an earlier hit) when the hit comes */
} ema_hit_verdict;

/* One hit. Sample indices are frames of the recording. */
typedef struct ema_hit {
    size_t trigger;        /* first frame whose |force| reaches the trigger level */
    size_t peak;           /* frame of the force peak */
    size_t pulse_start;    /* pulse: frames around the peak where |force| >= 2 % of the peak */
    size_t pulse_end;      /* one past the last pulse frame */
    double peak_n;         /* force at the peak, N (signed) */
    size_t block_start;    /* first recorded frame of the analysis block */
    size_t lead_zeros;     /* frames of zeros the block starts with, when the trigger is closer
                              to the recording's start than the pre-trigger time (every block
                              then has the trigger at the same place) */
    size_t block_len;      /* frames in the block, leading zeros included (0 until set) */
    ema_hit_verdict verdict;
    char reason[160];      /* "" when accepted, otherwise one line */
} ema_hit;

/* Text of a verdict ("accepted", "double hit", "overload", ...). */
EMA_API const char *ema_hit_verdict_name(ema_hit_verdict v);

/* Reject a hit with a verdict and a printf-style one-line reason, unless it is already
 * rejected (the first reason stays). NULL is a no-op. */
EMA_API void ema_hit_reject(ema_hit *hit, ema_hit_verdict v, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Find the hits in force[0..n) (physical units). A trigger is a crossing of trigger_level times
 * the largest |force| of the recording; pulses that start within max(50 ms, 20 pulse lengths)
 * after the previous pulse belong to the same hit (they make it a double hit). Fills at most
 * cap hits (trigger, peak, pulse, block_start = trigger - pretrigger, clamped at 0 with the
 * difference in lead_zeros) and sets
 * *n_found to the number found (which may exceed cap). Hits in a group of pulses get
 * EMA_HIT_DOUBLE. Returns EMA_OK, EMA_ENODATA (all-zero force, no trigger), EMA_EINVAL. */
EMA_API ema_status ema_hits_find(const double *force, size_t n, double fs_hz,
                                 const ema_processing *p, ema_hit *hits, size_t cap,
                                 size_t *n_found, ema_error *err);

/* Largest block length, frames, that fits every hit of hits[0..n_hits): the recorded frames from
 * its block start up to the next hit's block start, or the end of the recording (n_frames);
 * leading zeros then shorten the recorded part of a block. 0 if none fits. */
EMA_API size_t ema_hits_max_block(const ema_hit *hits, size_t n_hits, size_t n_frames);

/* Check the block of one hit: room, second pulse (above double_hit_level of the peak after the
 * pulse has ended), overload on any channel (runs of 3 or more equal samples at the block's
 * extreme, or samples within 2 LSB of full scale for integer data of `bits` bits).
 * chans: n_ch channel arrays of n frames each, raw sample values (before scaling);
 * force_ch: which of them is the force. Sets hit->verdict and hit->reason (keeps an earlier
 * rejection). */
EMA_API void ema_hit_check_block(ema_hit *hit, size_t block_len, const double *const *chans,
                                 size_t n_ch, size_t force_ch, size_t n, int bits, double fs_hz,
                                 const ema_processing *p);

#endif
