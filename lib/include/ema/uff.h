/* Universal File Format: datasets 58 (ASCII) and 58b (binary) read and written, 55 (mode shapes)
 * and 15/2411 (nodes) read, others skipped with a note. */
#ifndef EMA_UFF_H
#define EMA_UFF_H

#include <stddef.h>
#include "ema/status.h"
#include "ema/frfset.h"
#include "ema/modes.h"

/* (The dataset structs and ema_uff_read() / ema_uff_write() are declared here by the uff module.) */

/* Read every FRF (dataset 58, function type 4) of a UFF file into one set, with the coherence
 * datasets (function type 6) of the same node pairs when present. All FRFs must share one evenly
 * spaced frequency axis. The exponential-window time constant written by ema_uff_write_frf_set is
 * read back into exp_window_tau_s. Errors name the file, the dataset and the line.
 * Returns EMA_OK, EMA_EIO, EMA_EFORMAT, EMA_ENODATA (no FRF in the file), EMA_EDIM (axes differ),
 * EMA_ENOMEM. */
EMA_API ema_status ema_uff_read_frf_set(const char *path, ema_frf_set **out, ema_error *err);

/* Write a set as one dataset 58 per FRF (function type 4, complex ordinate over frequency in Hz),
 * followed by one coherence dataset 58 (function type 6) per FRF when the set has coherence.
 * binary: 0 for ASCII 58, 1 for 58b (little endian, 8-byte values). Atomic (ema_outfile).
 * Returns EMA_OK, EMA_EIO, EMA_EINVAL (NaN or Inf in the data). */
EMA_API ema_status ema_uff_write_frf_set(const char *path, const ema_frf_set *set, int binary,
                                         ema_error *err);

/* Write a mode set as datasets 55 (complex modal, one per mode). Atomic.
 * Returns EMA_OK, EMA_EIO, EMA_EINVAL. */
EMA_API ema_status ema_uff_write_modes(const char *path, const ema_mode_set *set, ema_error *err);

#endif
