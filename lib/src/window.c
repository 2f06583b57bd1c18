/* Force and exponential windows. */
#include <math.h>

#include "ema/window.h"

void ema_window_force(double *w, size_t n, size_t flat, size_t taper)
{
    for (size_t k = 0; k < n; k++) {
        if (k < flat)
            w[k] = 1.0;
        else if (k < flat + taper)
            w[k] = 0.5 * (1.0 + cos(M_PI * (double)(k - flat + 1) / (double)(taper + 1)));
        else
            w[k] = 0.0;
    }
}

void ema_window_exponential(double *w, size_t n, double dt_s, double tau_s)
{
    for (size_t k = 0; k < n; k++)
        w[k] = tau_s > 0 ? exp(-(double)k * dt_s / tau_s) : 1.0;
}

double ema_window_exp_tau(double duration_s, double end_value)
{
    if (!(end_value > 0) || end_value >= 1.0 || !(duration_s > 0))
        return 0.0;
    return -duration_s / log(end_value);
}

double ema_window_exp_damping(double tau_s, double f_hz)
{
    if (!(tau_s > 0) || !(f_hz > 0))
        return 0.0;
    return 1.0 / (tau_s * 2.0 * M_PI * f_hz);
}
