/* The "effect" object of ema-tire-1 files (lib/src/tire_effects.c), for tire.c's reader and
 * writer. */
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

#endif
