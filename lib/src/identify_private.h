/* Private steps of the identification chain shared by identify.c and wavenumber.c. */
#ifndef EMA_IDENTIFY_PRIVATE_H
#define EMA_IDENTIFY_PRIVATE_H

#include <complex.h>
#include <stddef.h>
#include "ema/identify.h"

/* LSFD of the n selected poles lam (data poles, sorted by frequency) on set over band_hz, and
 * their uncertainty (ema_pole_uncertainty with diagram d). Two poles that the data cannot tell
 * apart (closer in frequency than the half-power half-bandwidth zeta f of either, and than the
 * frequency uncertainty of each) are one mode found twice (clusters of one heavily damped
 * mode split over the orders; the fit of two coinciding poles is ill-conditioned and gives both
 * absurd residues): they are replaced by their mean and the fit redone, closest pair first.
 * lam, n: updated in place. fit, unc: receive the fit and n uncertainties (free()). merged:
 * receives the number of merges. Returns as ema_lsfd_fit and ema_pole_uncertainty. */
ema_status ema_identify_fit_poles(const ema_frf_set *set, const double *band_hz,
                                  double complex *lam, size_t *n, int residuals,
                                  const ema_stab_diagram *d, ema_lsfd_result **fit,
                                  ema_pole_uncertainty_result **unc, size_t *merged,
                                  ema_error *err);

#endif
