/* The damping fit inside the diagnosis's outputs. Not installed. */
#ifndef EMA_TIRE_DAMPING_PRIVATE_H
#define EMA_TIRE_DAMPING_PRIVATE_H

#include <stdio.h>
#include <jansson.h>
#include "ema/tire_damping.h"

/* The "damping" object of ema-diagnosis-1 (docs/formats.md). res NULL or without a fitted law:
 * {"best": null, "candidates": [], "evidence": why_none}. New reference, NULL when
 * out of memory. */
json_t *ema_tire_damping_json(const ema_tire_damping_result *res, const char *why_none);

/* The "## Damping" section of the Markdown diagnosis (why_none as above). */
void ema_tire_damping_md(FILE *f, const ema_tire_damping_result *res, const char *why_none);

#endif
