/* A set of frequency response functions on one uniform frequency axis: the data that flows from
 * `ema frf` to modal identification, synthesis and the tire model. */
#ifndef EMA_FRFSET_H
#define EMA_FRFSET_H

#include <complex.h>
#include <stddef.h>
#include "ema/status.h"
#include "ema/points.h"

/* What the response quantity of an FRF is. */
typedef enum ema_frf_type {
    EMA_FRF_ACCELERANCE = 0, /* (m/s^2)/N */
    EMA_FRF_MOBILITY,        /* (m/s)/N */
    EMA_FRF_RECEPTANCE       /* m/N */
} ema_frf_type;

/* n_frf FRFs, each sampled at f_k = f0_hz + k df_hz, k = 0..n_freq-1.
 * h and coherence are column-major n_freq x n_frf: FRF i, line k is h[k + i * n_freq].
 * Phase convention: H(w) = X(w)/F(w) with X(w) = sum x(t) e^{-i w t}, so a mass-spring receptance
 * is 1/(k - m w^2 + i c w): its phase goes from 0 towards -180 degrees through resonance.
 * Owns every array; allocate with ema_frf_set_alloc(), release with ema_frf_set_free(). */
typedef struct ema_frf_set {
    size_t n_freq;            /* frequency lines, >= 1 */
    size_t n_frf;             /* FRFs, >= 1 */
    double f0_hz;             /* first line, Hz, >= 0 */
    double df_hz;             /* line spacing, Hz, > 0 */
    ema_frf_type type;        /* response quantity */
    double complex *h;        /* n_freq * n_frf FRF values, response unit per newton */
    double *coherence;        /* n_freq * n_frf ordinary coherence in [0, 1], or NULL if absent */
    int *resp_node;           /* n_frf response node numbers */
    int *resp_dir;            /* n_frf response direction codes (EMA_DIR_*) */
    int *ref_node;            /* n_frf reference (excitation) node numbers */
    int *ref_dir;             /* n_frf reference direction codes */
    double exp_window_tau_s;  /* time constant of the exponential window applied to the responses,
                                 s; 0 if none. Every mode then carries an added damping
                                 ratio 1/(tau * omega_r), which identification removes. */
    size_t n_points;          /* entries in points (may be 0) */
    ema_point *points;        /* geometry of the nodes, if known (from a campaign); may be NULL */
    char warning[400];        /* what the file reader tolerated, for the tools to say once (a
                                 58b byte count that disagreed with record 7, ...); "" if none */
    double band_drop_db;      /* > 0 when the band was chosen from the data: it ends at the last
                                 line where the averaged force spectrum is within this many dB of
                                 its 0 Hz level (written to the UFF as an ID line); 0 otherwise */
} ema_frf_set;

/* Allocate a set with zeroed arrays (coherence too when with_coherence is non-zero).
 * Returns EMA_OK, EMA_EINVAL (n_freq or n_frf is 0, df_hz <= 0), EMA_ENOMEM. */
EMA_API ema_status ema_frf_set_alloc(ema_frf_set **out, size_t n_freq, size_t n_frf,
                                     int with_coherence, ema_error *err);

/* Release a set and everything it owns; NULL is a no-op. */
EMA_API void ema_frf_set_free(ema_frf_set *set);

/* Frequency of line k, Hz. */
static inline double ema_frf_set_freq(const ema_frf_set *s, size_t k)
{
    return s->f0_hz + (double)k * s->df_hz;
}

/* Name of an FRF type ("accelerance", "mobility", "receptance"). */
EMA_API const char *ema_frf_type_name(ema_frf_type type);

/* Parse an FRF type name; returns 0 on success, -1 if unknown. */
EMA_API int ema_frf_type_parse(const char *name, ema_frf_type *type);

/* Copy the point table into the set (replacing any it had). Returns EMA_OK or EMA_ENOMEM. */
EMA_API ema_status ema_frf_set_set_points(ema_frf_set *set, const ema_point *points, size_t n,
                                          ema_error *err);

/* Point of a node in the set's table, or NULL. */
EMA_API const ema_point *ema_frf_set_point(const ema_frf_set *set, int node);

#endif
