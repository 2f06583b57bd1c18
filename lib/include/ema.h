/* ema: experimental modal analysis toolkit with an in-plane tire model. Umbrella header. */
#ifndef EMA_H
#define EMA_H
#include "ema/status.h"
#include "ema/io.h"
#include "ema/points.h"
#include "ema/frfset.h"
#include "ema/modes.h"
#include "ema/campaign.h"
#include "ema/recording.h"
#include "ema/hits.h"
#include "ema/window.h"
#include "ema/frf.h"
#include "ema/uff.h"
#include "ema/modal.h"
#include "ema/mac.h"
#include "ema/plot.h"
#include "ema/tire.h"
#include "ema/tire_fit.h"
#include "ema/tire_effects.h"
#include "ema/simulate.h"
#include "ema/diagnose.h"
#include "ema/report.h"
#endif
