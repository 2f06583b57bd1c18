/* The one place that includes FFTW: <complex.h> first, so fftw_complex is C99 double complex.
 * FFTW's planner is not thread-safe: every plan is made under ema_fftw_lock(). */
#ifndef EMA_FFTW_PRIVATE_H
#define EMA_FFTW_PRIVATE_H
#include <complex.h>
#include <fftw3.h>

void ema_fftw_lock(void);
void ema_fftw_unlock(void);
#endif
