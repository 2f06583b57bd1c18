/* ema: experimental modal analysis toolkit with an in-plane tire model. Umbrella header. */
#ifndef EMA_H
#define EMA_H
#include "ema/status.h"
#include "ema/io.h"
#include "ema/points.h"
#include "ema/frfset.h"
#include "ema/modes.h"
#include "ema/uff.h"
#include "ema/simulate.h"
#include "ema/modal.h"
#include "ema/tire.h"
#include "ema/tire_fit.h"
#include "ema/tire_effects.h"
#include "ema/diagnose.h"
#endif
