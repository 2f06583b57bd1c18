/* The "effect" object of ema-tire-1 files (lib/src/tire_effects.c), for tire.c's reader and
 * writer, and the empty mode set of the tire models, for tire_fd.c. */
#ifndef EMA_TIRE_EFFECTS_PRIVATE_H
#define EMA_TIRE_EFFECTS_PRIVATE_H

#include <jansson.h>
#include "ema/tire_effects.h"

/* Read the optional "effect" object of root into p (absent: p unchanged). EMA_EFORMAT names the
 * key. */
ema_status ema_tire_effect_json_read(const json_t *root, ema_tire_params *p, ema_error *err);

/* The "effect" object of p ({"name": ..., the active effect's fields}); NULL for the baseline
 * or when out of memory (*oom set). */
json_t *ema_tire_effect_json(const ema_tire_params *p, int *oom);

/* A new mode set of n_modes modes on the radial DOFs of an n_segments model: tread segment i
 * (node EMA_TIRE_TREAD_NODE0 + i) at DOF i, sidewall mass i (EMA_TIRE_SIDEWALL_NODE0 + i) at DOF
 * n_segments + i, both at 360 i / n_segments degrees, and with rim non-zero the rim (node
 * EMA_TIRE_RIM_NODE, at 0 degrees) at DOF 2 n_segments; with the points table, method
 * "tire-model", scaling "mass-normalised", the modes as ema_mode_set_alloc() leaves them.
 * n_segments >= 1. out: receives the set (free with ema_mode_set_free()).
 * Returns EMA_OK or EMA_ENOMEM. */
ema_status ema_tire_mode_set_new(int n_segments, int rim, size_t n_modes, ema_mode_set **out,
                                 ema_error *err);

#endif
