/* Internals shared by the tire model's solver files.
 *
 * The tire model is two layers. Parameters (tire.c): ema_tire_params, their ranges and defaults,
 * the extensions' names, fields and identified parameters, the damping law and the ema-tire-1
 * file; it calls no solver. Solvers, built on the parameters: tire_effects.c (the per-harmonic
 * problems of every model, the dense assembly of the extended models, their mode sets) and, on
 * top of it, tire_fd.c (the closed form, the paper's finite-difference model, ema_tire_modes,
 * transfer functions). Nothing in tire_effects.c calls tire_fd.c. */
#ifndef EMA_TIRE_PRIVATE_H
#define EMA_TIRE_PRIVATE_H

#include "ema/tire_effects.h"

/* A new mode set of n_modes modes on the radial DOFs of an n_segments model: tread segment i
 * (node EMA_TIRE_TREAD_NODE0 + i) at DOF i, sidewall mass i (ema_tire_sidewall_node0() + i) at
 * DOF n_segments + i, both at 360 i / n_segments degrees, and with rim non-zero the rim (node
 * ema_tire_rim_node(), at 0 degrees) at DOF 2 n_segments; with the points table, method
 * "tire-model", scaling "mass-normalised", the modes as ema_mode_set_alloc() leaves them.
 * n_segments >= 1. out: receives the set (free with ema_mode_set_free()).
 * Returns EMA_OK or EMA_ENOMEM. */
ema_status ema_tire_mode_set_new(int n_segments, int rim, size_t n_modes, ema_mode_set **out,
                                 ema_error *err);

/* ema_tire_effect_harmonic() of every n = n_lo..n_hi (both valid for it, n_lo <= n_hi) at
 * once: f_cos_hz[n - n_lo][f], f_sin_hz[n - n_lo][f] (n_hi - n_lo + 1 rows each). The sensor
 * mass's secular equation shares one spectrum between them. */
ema_status ema_tire_effect_harmonics(const ema_tire_params *p, int n_segments, int n_lo,
                                     int n_hi, double (*f_cos_hz)[2], double (*f_sin_hz)[2],
                                     ema_error *err);

#endif
