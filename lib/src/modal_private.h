/* Private helpers shared by the modal identification modules (lsce, plscf, stab, lsfd, synth). */
#ifndef EMA_MODAL_PRIVATE_H
#define EMA_MODAL_PRIVATE_H

#include <complex.h>
#include <stddef.h>
#include "ema/modal.h"

/* Lines of set inside band_hz (NULL or {0,0}: all), 0 Hz excluded: first line k0, count n.
 * Returns EMA_OK or EMA_EINVAL when fewer than min_lines fall inside. */
ema_status ema_modal_band_lines(const ema_frf_set *set, const double *band_hz, size_t min_lines,
                                size_t *k0, size_t *n, ema_error *err);

/* Check the ranges of a configuration. */
ema_status ema_modal_config_check(const ema_modal_config *cfg, ema_error *err);

/* Growable diagram under construction. */
typedef struct ema_diag_builder {
    ema_stab_diagram *d;
    size_t cap;
} ema_diag_builder;

/* Start an empty diagram (vec_len may be 0). */
ema_status ema_diag_begin(ema_diag_builder *b, const char *method, const ema_frf_set *set,
                          const ema_modal_config *cfg, size_t k0, size_t n, size_t vec_len,
                          ema_error *err);

/* Append the physical ones of the n data poles lam (rad/s) of one order, sorted by frequency,
 * with their mode vectors (vec: n x vec_len, pole j at j * vec_len, or NULL). */
ema_status ema_diag_push_order(ema_diag_builder *b, const ema_frf_set *set,
                               const ema_modal_config *cfg, int order, const double complex *lam,
                               const double complex *vec, size_t n, ema_error *err);

/* Finish: classify, or EMA_ENODATA if no pole; frees the diagram on failure. */
ema_status ema_diag_end(ema_diag_builder *b, const ema_modal_config *cfg,
                        ema_stab_diagram **out, ema_error *err);

/* Seconds spent in the stages of one ema_lsce_poles() call, wall clock (*_s) and CPU time of
 * the process (*_cpu_s), for ema_identify()'s timing and the benchmark. */
typedef struct ema_lsce_timing {
    double ir_s;       /* the band's impulse responses (inverse FFT) */
    double virtual_s;  /* the SVD compression into virtual responses */
    double qr_s;       /* the least-squares matrix and its QR factorisation */
    double poles_s;    /* per order: coefficients and the roots (poles) */
    double vectors_s;  /* per order: mode vectors of the poles in the band */
    double classify_s; /* stabilization classes over the orders */
    double ir_cpu_s, virtual_cpu_s, qr_cpu_s, poles_cpu_s, vectors_cpu_s, classify_cpu_s;
    size_t n_orders;   /* orders computed */
    size_t n_aberth;   /* of which with roots by the Ehrlich-Aberth iteration */
} ema_lsce_timing;

/* ema_lsce_poles() that also fills tm (may be NULL). */
ema_status ema_lsce_poles_timed(const ema_frf_set *set, const ema_modal_config *cfg,
                                ema_stab_diagram **out, ema_lsce_timing *tm, ema_error *err);

/* ema_lsce_poles() with the roots of every order taken as the eigenvalues of the block
 * companion matrix (LAPACK zgeev) instead of the Ehrlich-Aberth iteration: the reference that
 * the tests compare the iteration's poles and modes with. */
ema_status ema_lsce_poles_companion(const ema_frf_set *set, const ema_modal_config *cfg,
                                    ema_stab_diagram **out, ema_error *err);

/* Roots of the monic matrix polynomial w^p I - sum_j B_j w^(p-j), B_j the m x m block at rows
 * (j - 1) m of C (p m x m, leading dimension ldc; the block companion matrix with first block
 * row [B_1 .. B_p] has these eigenvalues), by the Ehrlich-Aberth iteration from the p m
 * estimates in w, updated in place. Returns 0 when every estimate converged, -1 otherwise. */
int ema_lsce_aberth(double complex *w, const double complex *C, size_t ldc, size_t p, size_t m);

/* Pole with the exponential-window damping removed (tau_s <= 0: unchanged). */
static inline double complex ema_modal_unwindow(double complex lam, double tau_s)
{
    return tau_s > 0 ? lam + 1.0 / tau_s : lam;
}

/* Exponent q of the FRF quantity over receptance: H = (i w)^q H_rec. */
static inline int ema_modal_q(ema_frf_type t)
{
    return t == EMA_FRF_ACCELERANCE ? 2 : t == EMA_FRF_MOBILITY ? 1 : 0;
}

#endif
