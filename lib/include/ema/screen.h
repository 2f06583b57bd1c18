/* Screening of FRF sets before modal identification: FRFs that are zero, constant or at the
 * noise floor carry no information on the poles (a fixed rim's accelerometer, a dead channel)
 * and are named and left out. See docs/modal.md, "Dead and noise-floor FRFs". */
#ifndef EMA_SCREEN_H
#define EMA_SCREEN_H

#include <stddef.h>
#include "ema/status.h"
#include "ema/frfset.h"

/* What screening found an FRF to be. */
typedef enum ema_frf_verdict {
    EMA_FRF_LIVE = 0,     /* a response: used */
    EMA_FRF_ZERO = 1,     /* every value in the band is 0 (below 1e-12 of the set's largest) */
    EMA_FRF_CONSTANT = 2, /* the same value at every line of the band (within 1e-9) */
    EMA_FRF_NOISE = 3     /* at the noise floor: rough from line to line like noise, or a
                             median coherence below the limit */
} ema_frf_verdict;

/* Limits of the screening. Start from ema_screen_config_default(). */
typedef struct ema_screen_config {
    double max_roughness;   /* an FRF whose roughness (see ema_screen_entry) is above this is at
                               the noise floor, in (0, 10] (default 0.5: half the roughness of
                               pure noise, a median signal-to-noise ratio of about 0 dB) */
    double min_coherence;   /* an FRF whose median coherence over the band is below this is at
                               the noise floor, in [0, 1] (default 0.5: a signal-to-noise ratio
                               of 0 dB); used only when the set's coherence varies (a single
                               average gives coherence 1 everywhere) */
} ema_screen_config;

/* Defaults of the fields above. */
EMA_API ema_screen_config ema_screen_config_default(void);

/* What was measured on one FRF. */
typedef struct ema_screen_entry {
    ema_frf_verdict verdict;
    double roughness;        /* median over the band of |H[k+1] - 2 H[k] + H[k-1]|^2 divided by
                                R0 times the median of |H[k]|^2, where R0 is that ratio for
                                white noise: 6, or with an exponential window of time constant
                                tau on blocks of 1/df s, 6 - 8 Re r1 + 2 Re r2 with
                                r_j = a / (a + 2 pi i j), a = 2 / (tau df). About 1 for noise,
                                below 0.01 for an FRF with resonances wider than a few lines;
                                NaN for a zero FRF or a band of fewer than 8 lines */
    double median_coherence; /* median coherence over the band, NaN when the set has none or it
                                is 1 everywhere */
    double level_db;         /* RMS over the band against the largest RMS among the FRFs of the
                                same reference, dB (<= 0; -Inf for a zero FRF) */
} ema_screen_entry;

/* Screen every FRF of set over band_hz (NULL or {0, 0}: the whole axis; 0 Hz never used).
 * cfg: NULL for the defaults. out: n_frf entries, caller-owned.
 * Returns EMA_OK, EMA_EINVAL (band with no line, limits out of range). */
EMA_API ema_status ema_screen_frfs(const ema_frf_set *set, const double *band_hz,
                                   const ema_screen_config *cfg, ema_screen_entry *out,
                                   ema_error *err);

/* Name of a verdict: "live", "zero", "constant", "noise". */
EMA_API const char *ema_frf_verdict_name(ema_frf_verdict v);

/* A new set holding the FRFs i of set with keep[i] non-zero, in order, with the same axis, type,
 * window and points (coherence too when set has it). Returns EMA_OK, EMA_EINVAL (nothing kept),
 * EMA_ENOMEM. */
EMA_API ema_status ema_frf_set_subset(const ema_frf_set *set, const unsigned char *keep,
                                      ema_frf_set **out, ema_error *err);

#endif
