/* The identification chain of `ema modes`: FRF screening, the choice between identification per
 * circumferential wavenumber and on the whole set, poles, selection, LSFD shapes and an
 * uncertainty per mode. See docs/modal.md. */
#ifndef EMA_IDENTIFY_H
#define EMA_IDENTIFY_H

#include <complex.h>
#include <stddef.h>
#include "ema/status.h"
#include "ema/frfset.h"
#include "ema/modal.h"
#include "ema/modes.h"
#include "ema/screen.h"

/* Uncertainty of one identified pole, from the FRFs it was fitted to. */
typedef struct ema_pole_uncertainty_result {
    double frequency_hz;         /* 1-sigma of the natural frequency, Hz: the root sum of
                                    squares of order_spread_hz, step_hz and misfit_hz times
                                    max(1, consistency) */
    double damping;              /* the same for the damping ratio */
    double order_spread_hz;      /* standard deviation of the frequencies of the pole over the
                                    upper half of the model orders (per order the nearest pole
                                    of class freq+damp or better within 0.2 %), Hz; NaN with
                                    fewer than three orders or no diagram */
    double order_spread_damping; /* the same for the damping ratio */
    double step_hz;              /* |change of frequency| of one Gauss-Newton step of the pole
                                    towards the least-squares optimum of the FRFs (residues and
                                    residuals re-fitted), Hz: how far the estimator's pole is
                                    from the fit's optimum */
    double step_damping;         /* the same for the damping ratio */
    double misfit_hz;            /* linearised standard deviation from the residual misfit
                                    (sigma^2 (J^T J)^-1 of the variable-projection Jacobian, all
                                    poles free), Hz */
    double misfit_damping;       /* the same for the damping ratio */
    double consistency;          /* sqrt(chi^2 / dof) of the single-FRF estimates of the pole
                                    about their weighted mean: about 1 when the FRFs agree
                                    within their noise, larger when they see different poles;
                                    NaN when fewer than two FRFs see the pole */
    size_t n_frf_seen;           /* FRFs whose information on the pole is at least 1e-4 of the
                                    best one's */
} ema_pole_uncertainty_result;

/* Uncertainty of the poles of an LSFD fit. set: the FRFs fitted (not modified); fit: its
 * result (ema_lsfd_fit with the same residuals flag); d: the diagram the poles were selected
 * from, or NULL (no spread over orders). out: fit->n_modes entries, caller-owned.
 * Returns EMA_OK, EMA_EDIM, EMA_EINVAL (too few lines), EMA_ENOMEM. */
EMA_API ema_status ema_pole_uncertainty(const ema_frf_set *set, const ema_lsfd_result *fit,
                                        const ema_stab_diagram *d, int residuals,
                                        ema_pole_uncertainty_result *out, ema_error *err);

/* Which identification. */
typedef enum ema_route {
    EMA_ROUTE_AUTO = 0,       /* per wavenumber when one side of the FRF grid is a ring of
                                 uniformly spaced points (angles in the set's points), else the
                                 whole set */
    EMA_ROUTE_WAVENUMBER = 1, /* per wavenumber; an error when there is no ring */
    EMA_ROUTE_WHOLE_SET = 2   /* one estimation on every FRF */
} ema_route;

/* Settings of ema_identify(). Start from ema_identify_config_default(). */
typedef struct ema_identify_config {
    ema_modal_config modal; /* band, orders, tolerances of the estimators */
    int order_max_given;    /* 0 (default): modal.order_max is replaced by the estimator's
                               default on the whole set with pLSCF
                               (ema_plscf_default_order_max); 1: used as given */
    int method;             /* 0 (default): pLSCF per wavenumber, LSCE on the whole set;
                               1: LSCE; 2: pLSCF */
    int route;              /* ema_route (default EMA_ROUTE_AUTO) */
    int screen;             /* 1 (default): FRFs that are zero, constant or at the noise floor
                               are left out (ema_screen_frfs); 0: every FRF is used */
    ema_screen_config screen_cfg; /* limits of the screening */
    int residuals;          /* fit lower and upper residuals in LSFD (default 1) */
    const double *select_hz; /* manual selection: the poles nearest these frequencies
                               (ema_stab_pick); NULL (default) for the automatic selection.
                               Implies the whole set with EMA_ROUTE_AUTO. */
    size_t n_select;        /* entries of select_hz */
    int uncertainty;        /* 1 (default): frequency and damping uncertainty per mode and the
                               contaminated flag in the modes; 0: left NaN / -1 (they are
                               computed all the same: a mode found twice is merged by them) */
} ema_identify_config;

/* Defaults of the fields above. */
EMA_API ema_identify_config ema_identify_config_default(void);

/* Wall-clock and CPU time of one stage of ema_identify(). */
typedef struct ema_stage_time {
    double wall_s; /* elapsed time (monotonic clock), seconds, >= 0; NaN when the route does
                      not measure this stage on its own */
    double cpu_s;  /* CPU time of the process over the stage (every thread), seconds, >= 0;
                      NaN likewise */
} ema_stage_time;

/* Where the time of one ema_identify() call went. The stages do not overlap, so the measured
 * ones sum to at most total (the rest is bookkeeping between them). */
typedef struct ema_identify_timing {
    ema_stage_time screening;      /* FRF screening, the choice of route, the subset used */
    ema_stage_time impulse;        /* LSCE: the band's impulse responses (inverse FFT) and their
                                      compression into virtual responses (SVD); NaN otherwise */
    ema_stage_time least_squares;  /* LSCE: the least-squares matrix and its QR factorisation;
                                      NaN otherwise (pLSCF's normal equations are in poles) */
    ema_stage_time poles;          /* poles of every model order (LSCE: the coefficients from
                                      the QR and the roots; pLSCF: its whole estimation, normal
                                      equations and stabilization classes included) */
    ema_stage_time mode_vectors;   /* LSCE: the mode vectors of every order (for the MAC of the
                                      stabilization classes); NaN otherwise */
    ema_stage_time stabilization;  /* stabilization classes (LSCE) and the automatic or manual
                                      selection of the poles */
    ema_stage_time lsfd;           /* LSFD shapes and residuals, the merging of a mode found
                                      twice, the uncertainty per mode, the mode set */
    ema_stage_time per_wavenumber; /* per-wavenumber route: every stage of every harmonic (from
                                      impulse to lsfd, which are then NaN); NaN on the whole
                                      set */
    ema_stage_time total;          /* the whole ema_identify() call */
} ema_identify_timing;

/* Everything ema_identify() produced. Release with ema_identify_result_free(). */
typedef struct ema_identify_result {
    ema_mode_set *modes;       /* the modes, with route, ring size, excluded FRFs and DOFs */
    ema_stab_diagram *diagram; /* every pole of every order (per wavenumber: of every harmonic
                                  identified) */
    ema_frf_set *used;         /* the FRFs identified (the input without the excluded ones) */
    ema_lsfd_result *fit;      /* LSFD over the FRFs of used */
    size_t n_frf;              /* FRFs of the input set */
    ema_screen_entry *screen;  /* n_frf screening results, NULL when not screened */
    unsigned char *excluded;   /* n_frf flags: 1 = left out */
    char note[320];            /* why the whole set was identified when the route was AUTO and
                                  no ring was found; "" otherwise */
    ema_identify_timing timing; /* seconds per stage of this call (set on success) */
} ema_identify_result;

/* Release the contents of a result (the struct itself is the caller's); NULL is a no-op. */
EMA_API void ema_identify_result_free(ema_identify_result *r);

/* Identify modes from an FRF set: screening (zero, constant and noise-floor FRFs left out), the
 * route (per wavenumber, ema_wavenumber_modes, or on the whole set: poles, automatic or manual
 * selection, LSFD, ema_modal_modes), uncertainty per mode. DOFs measured only by excluded FRFs
 * are kept in the shapes with zero entries and listed in the mode set's excluded_dofs.
 * set: FRFs and points (not modified). cfg: NULL for the defaults. res: filled (zeroed first).
 * Returns EMA_OK, EMA_EINVAL (settings; every FRF excluded; no ring with
 * EMA_ROUTE_WAVENUMBER), EMA_ENODATA (no mode), EMA_ENOMEM, or an estimator's error. */
EMA_API ema_status ema_identify(const ema_frf_set *set, const ema_identify_config *cfg,
                                ema_identify_result *res, ema_error *err);

#endif
