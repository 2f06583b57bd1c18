/* Time windows for impact testing: the force window over the pulse and the exponential window. */
#ifndef EMA_WINDOW_H
#define EMA_WINDOW_H

#include <stddef.h>
#include "ema/status.h"

/* Force window over n samples: 1 on [0, flat), then a half-cosine taper down to 0 over the next
 * taper samples, 0 after. flat + taper may exceed n. w: n values (caller-owned). */
EMA_API void ema_window_force(double *w, size_t n, size_t flat, size_t taper);

/* Exponential window w_k = exp(-k dt / tau_s) over n samples. Applied to both force and response
 * of a hit it turns the FRF into that of the same structure with every pole moved left by 1/tau:
 * mode r gains the damping ratio 1/(tau_s omega_r), and its residue (the FRF's level) is unchanged.
 * Windows on transients are not amplitude-normalised. */
EMA_API void ema_window_exponential(double *w, size_t n, double dt_s, double tau_s);

/* Time constant, s, of the exponential window whose value after duration_s is end_value
 * (0 < end_value < 1): tau = -duration_s / ln(end_value). Returns 0 (no window) for end_value >= 1. */
EMA_API double ema_window_exp_tau(double duration_s, double end_value);

/* Added damping ratio of a mode at f_hz under an exponential window of time constant tau_s:
 * 1 / (tau_s 2 pi f_hz); 0 when tau_s is 0. */
EMA_API double ema_window_exp_damping(double tau_s, double f_hz);

#endif
