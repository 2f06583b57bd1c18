/* Damping of the in-plane tire model identified from measured modal damping ratios: proportional
 * laws (a uniform loss factor, Rayleigh, a three-term Caughey series) and a modal strain-energy
 * law with one loss factor per stiffness term of a tire model, each fitted by non-negative linear
 * least squares on the damping ratios in percentage points, with standard errors, AICc, BIC and
 * a leave-one-mode-out error, and the best named. The strain-energy fractions come from the
 * tire model's shapes per wavenumber. See docs/diagnosis.md ("Damping"). */
#ifndef EMA_TIRE_DAMPING_H
#define EMA_TIRE_DAMPING_H

#include <stddef.h>
#include "ema/status.h"
#include "ema/tire.h"
#include "ema/tire_fit.h"

/* Stiffness terms of the strain energy of the tire model. Per unit length, for the pattern
 * w = W cos(n theta), v = V cos(n theta) and q the symbol of d/ds (n / R for the continuous
 * model, 2 sin(pi n / N) / ds for N segments), the energies of docs/tire-model.md. */
typedef enum ema_tire_energy_term {
    EMA_TIRE_TERM_EI = 0,  /* tread bending, EI q^4 W^2 ("EI") */
    EMA_TIRE_TERM_T,       /* inflation tension, T q^2 W^2 ("T") */
    EMA_TIRE_TERM_K1,      /* upper sidewall spring, k1 (W - V)^2 ("k1") */
    EMA_TIRE_TERM_K2,      /* lower sidewall spring, k2 V^2 ("k2") */
    EMA_TIRE_TERM_GS,      /* sidewall-shear-coupling, G_s q^2 V^2 ("G_s") */
    EMA_TIRE_TERM_KHUB,    /* rim-flexibility, the hub mounting k_h ("k_hub") */
    EMA_TIRE_TERM_KGA,     /* tread-rotary-inertia, the shear kGA (q W - Psi)^2 ("kappa_GA") */
    EMA_TIRE_TERM_KT,      /* tangential-stiffness, the tangential foundation k_t U^2 ("k_t") */
    EMA_TIRE_TERM_EA,      /* tangential-stiffness, the membrane EA (W / R - q U)^2 ("EA") */
    EMA_TIRE_TERM_COUNT
} ema_tire_energy_term;

/* Short name of a term ("EI", "T", "k1", "k2", "G_s", "k_hub", "kappa_GA", "k_t", "EA"), "?" if
 * out of range. */
EMA_API const char *ema_tire_energy_term_name(int term);

/* The terms of p's model: bit 1u << EMA_TIRE_TERM_* of each stiffness of its effect (EI, T, k1,
 * k2 always; G_s, k_hub, kappa_GA, or k_t and EA with their effect). */
EMA_API unsigned ema_tire_energy_terms(const ema_tire_params *p);

/* How ema_tire_mode_energy_compute() computes the energies. */
typedef enum ema_tire_energy_method {
    EMA_TIRE_ENERGY_AUTO = 0,     /* closed form where it exists, else sensitivity */
    EMA_TIRE_ENERGY_CLOSED_FORM,  /* the 2x2 problem per wavenumber and its shape: the paper's
                                     model and sidewall-shear-coupling (nonuniformity and
                                     sensor-mass: their symmetric model) */
    EMA_TIRE_ENERGY_SENSITIVITY   /* U_j = k_j d(omega^2)/d(k_j) of the per-harmonic frequency
                                     (ema_tire_effect_harmonic), central differences: every
                                     symmetric model */
} ema_tire_energy_method;

/* Strain energy of one mode, normalised so that its kinetic term (m_t W^2 + m_s V^2 for the
 * paper's model: the mode's mass per unit length) is 1. */
typedef struct ema_tire_mode_energy {
    double omega2;                         /* eigenvalue omega^2, rad^2/s^2 */
    double term[EMA_TIRE_TERM_COUNT];      /* strain energy of each term (0 for the terms the
                                              model does not have), rad^2/s^2; their sum equals
                                              omega2 (closed form: a check, computed from the
                                              shape; sensitivity: to the differencing error) */
    double fraction[EMA_TIRE_TERM_COUNT];  /* term / sum of the terms, [0, 1] */
    double ratio;                          /* sidewall-to-tread amplitude V / W (closed form;
                                              NaN for the sensitivity method) */
} ema_tire_mode_energy;

/* Strain energy of the mode of family (EMA_TIRE_FAMILY_SAME / _OPPOSITE) and wavenumber n of p's
 * model: n_segments = 0 the continuous model, else the finite-difference symbols of N segments
 * (0 <= n <= N/2). Nonuniformity and sensor-mass use the shapes of their symmetric model (the
 * effect off): the energies are then off by the order of the added mass ratio (the sensor mass's
 * frequencies themselves are exact, ema_tire_effect_harmonic, its shapes are not).
 * Returns EMA_OK, EMA_EINVAL (p out of range, family, n, n_segments; the closed form asked for an
 * effect it does not cover), EMA_EINTERNAL (the terms do not add up to omega^2 within 1e-6: a
 * stiffness of the model that this function does not know). */
EMA_API ema_status ema_tire_mode_energy_compute(const ema_tire_params *p, int n_segments,
                                                int family, int n,
                                                ema_tire_energy_method method,
                                                ema_tire_mode_energy *out, ema_error *err);

/* Damping laws fitted and ranked (names in the ema-diagnosis-1 file). omega = 2 pi f, the
 * measured frequency in the fit, the model's in ema_tire_damping_predict(). */
typedef enum ema_tire_damping_law {
    EMA_TIRE_LAW_UNIFORM = 0,  /* "uniform-loss-factor": zeta = eta / 2 (one loss factor for the
                                  whole structure) */
    EMA_TIRE_LAW_RAYLEIGH,     /* "rayleigh": C = alpha M + beta K,
                                  zeta = alpha / (2 omega) + beta omega / 2 */
    EMA_TIRE_LAW_CAUGHEY,      /* "caughey": C = a0 M + a1 K + a2 K M^-1 K,
                                  zeta = (a0 / omega + a1 omega + a2 omega^3) / 2 */
    EMA_TIRE_LAW_MSE,          /* "modal-strain-energy": zeta = (1/2) sum_j eta_j U_j / U, one
                                  loss factor per stiffness term with strain energy */
    EMA_TIRE_LAW_COUNT
} ema_tire_damping_law;

/* Name of a law ("uniform-loss-factor", "rayleigh", "caughey", "modal-strain-energy"), "?" if out
 * of range. */
EMA_API const char *ema_tire_damping_law_name(int law);

/* Settings. Start from ema_tire_damping_config_default(). */
typedef struct ema_tire_damping_config {
    unsigned laws;        /* candidates: bit 1u << EMA_TIRE_LAW_* (all four) */
    int n_segments;       /* energies of the continuous model (0) or of the FD symbols of N
                             segments, 3..EMA_TIRE_MAX_SEGMENTS */
    double aicc_margin;   /* the law with the lowest AICc is named unless one with fewer
                             parameters is within this margin of it (then the smallest such),
                             >= 0 (2) */
    double min_energy_fraction; /* a stiffness term that stores less than this share of the
                             strain energy in every measured mode gets no loss factor (a loss
                             factor of 1 would move no ratio by more than half of it), [0, 0.5)
                             (1e-3) */
} ema_tire_damping_config;

EMA_API void ema_tire_damping_config_default(ema_tire_damping_config *cfg);

/* Most parameters of a law. */
#define EMA_TIRE_DAMPING_MAX_PAR 8

/* One fitted law. Parameter values are in the unit of their name: eta_* and eta (loss factors,
 * -), alpha_per_s and a0_per_s (1/s), beta_s and a1_s (s), a2_s3 (s^3); all >= 0. */
typedef struct ema_tire_damping_candidate {
    ema_tire_damping_law law;
    int ok;                    /* 1 if fitted (enough modes for its parameters: m >= k + 2) */
    int n_params;              /* k */
    int term[EMA_TIRE_DAMPING_MAX_PAR];       /* modal-strain-energy: the energy term of each
                                                 loss factor; -1 for the other laws */
    char param_name[EMA_TIRE_DAMPING_MAX_PAR][16]; /* "alpha_per_s", "eta_T", ... */
    double value[EMA_TIRE_DAMPING_MAX_PAR];
    double std_error[EMA_TIRE_DAMPING_MAX_PAR];   /* from sigma^2 (A^T A)^-1 over the parameters
                                                     off their bound, sigma^2 = RSS / (m - k');
                                                     NaN at the bound or when m = k' */
    int at_bound[EMA_TIRE_DAMPING_MAX_PAR];       /* 1 if the fit holds it at 0 */
    double rss_pts2;           /* sum of squared residuals, percentage points^2 */
    double rms_error_pts;      /* RMS of predicted - measured damping ratio, percentage points */
    double max_error_pts;      /* largest |predicted - measured|, percentage points */
    double aicc, bic;          /* m ln(RSS/m) + 2k + 2k(k+1)/(m-k-1); m ln(RSS/m) + k ln m */
    double cv_rms_error_pts;   /* leave-one-mode-out RMS error, percentage points */
    double *predicted;         /* per mode, damping ratio (0.02 = 2 %) */
    double *error_pts;         /* per mode, 100 (predicted - measured) */
} ema_tire_damping_candidate;

/* Outcome. Owns everything; ema_tire_damping_result_free(). */
typedef struct ema_tire_damping_result {
    size_t n_modes;                  /* modes with a measured damping ratio, used */
    ema_tire_measured_mode *modes;   /* their copy */
    double *fraction;                /* strain-energy fractions, fraction[i * EMA_TIRE_TERM_COUNT
                                        + j] for mode i, term j */
    ema_tire_params model;           /* the tire model the fractions come from */
    int n_segments;                  /* its discretisation (0 = continuous) */
    unsigned terms;                  /* terms of the model (ema_tire_energy_terms) */
    unsigned terms_without_energy;   /* of these, the terms that store less than
                                        min_energy_fraction of the strain energy of every mode
                                        (a stiffness at or near 0): no loss factor for them */
    size_t n_candidates;
    ema_tire_damping_candidate cand[EMA_TIRE_LAW_COUNT]; /* the fitted laws, in law order */
    int best;                        /* index into cand of the law named; -1 if none fitted */
    double aicc_margin;
    double min_energy_fraction;
    char evidence[2048];             /* one paragraph */
} ema_tire_damping_result;

/* Fit every law of cfg to the measured damping ratios of meas (modes with a finite ratio in
 * [0, 1), a family and n; the others are skipped) with the strain-energy fractions of model
 * (ema_tire_mode_energy_compute, EMA_TIRE_ENERGY_AUTO), rank them by AICc and name the best.
 * meas and model are kept by the caller. out: new result.
 * Returns EMA_OK, EMA_EINVAL (configuration, model out of range), EMA_ENODATA (fewer than 3
 * modes with a damping ratio), EMA_ENOMEM, EMA_EINTERNAL. */
EMA_API ema_status ema_tire_damping_fit(const ema_tire_measured *meas,
                                        const ema_tire_params *model,
                                        const ema_tire_damping_config *cfg,
                                        ema_tire_damping_result **out, ema_error *err);

/* Release a result; NULL is a no-op. */
EMA_API void ema_tire_damping_result_free(ema_tire_damping_result *res);

/* Damping ratio that candidate k of res gives the mode of family and wavenumber n of res's model:
 * the proportional laws at the model's frequency of that mode, the strain-energy law with its
 * energies (NaN if k is not fitted or the mode cannot be computed). */
EMA_API double ema_tire_damping_predict(const ema_tire_damping_result *res, int k, int family,
                                        int n);

/* Candidate k of res as the damping model of p (p keeps everything else; it is normally res's
 * model): rayleigh as EMA_TIRE_DAMPING_RAYLEIGH with its alpha and beta; every other law as
 * EMA_TIRE_DAMPING_MODAL with zeta_same[n] / zeta_opposite[n] = ema_tire_damping_predict() for
 * n = 0..EMA_TIRE_MAX_N (n_segments / 2 for an FD model) and zeta0 their mean (the ratio of
 * modes of higher n). Returns EMA_OK, EMA_EINVAL (k not fitted, a ratio outside [0, 1)). */
EMA_API ema_status ema_tire_damping_apply(const ema_tire_damping_result *res, int k,
                                          ema_tire_params *p, ema_error *err);

#endif
