/* Diagnosis of the tire model against measured modes: every candidate extension
 * (ema/tire_effects.h) is identified on the measured frequencies with the genetic algorithm and
 * the bounded Levenberg-Marquardt of ema/tire_fit.h, each mode weighed by its frequency
 * uncertainty; candidates are scored by per-mode errors, the likelihood (AICc, BIC) and a
 * leave-one-mode-out cross-validated error, and one is named only when it beats the paper's model
 * decisively and changes some predicted frequency by more than its uncertainty. See
 * docs/diagnosis.md. */
#ifndef EMA_DIAGNOSE_H
#define EMA_DIAGNOSE_H

#include <stddef.h>
#include <stdint.h>
#include "ema/status.h"
#include "ema/frfset.h"
#include "ema/tire.h"
#include "ema/tire_effects.h"
#include "ema/tire_fit.h"
#include "ema/tire_damping.h"

/* Settings. Start from ema_diagnose_config_default(). */
typedef struct ema_diagnose_config {
    unsigned effects;          /* candidates: bit 1u << EMA_TIRE_EFFECT_* (all seven); the
                                  baseline is always fitted */
    ema_tire_params start;     /* start values of the identified stiffnesses (EI, T, k1, k2), the
                                  fixed masses and the fixed effect parameters (GL073A defaults) */
    int n_segments;            /* model of the fit: 0 = continuous (0), else FD symbols of N
                                  segments, 3..EMA_TIRE_MAX_SEGMENTS_DFT */
    int generations;           /* genetic algorithm generations per candidate, >= 1 (100) */
    uint64_t seed;             /* genetic algorithm seed (1) */
    double aicc_margin;        /* a candidate is named only if AICc(candidate) - AICc(baseline)
                                  <= aicc_margin, < 0 (-10) */
    double cv_ratio;           /* ... and its cross-validated RMS error is at most the baseline's
                                  divided by cv_ratio, >= 1 (1.5) */
    double matter_sigma;       /* ... and it moves some predicted frequency away from the
                                  baseline's by more than matter_sigma times that mode's frequency
                                  uncertainty, > 0 (1) */
    double uncertainty_default; /* relative frequency uncertainty of a mode that states none,
                                  (0, 0.1] (1e-3: 0.1 %) */
    double uncertainty_min;    /* smallest relative uncertainty a mode is given (a stated one
                                  below it is raised to it), (0, uncertainty_default] (1e-4) */
    int free_sidewall_mass;    /* 1: identify m_s (m_t is the scale) in every candidate fitted to
                                  at least as many modes as its parameters + 3; 0: m_s fixed (1) */
    int procedure_n_min, procedure_n_max; /* the paper's procedure: the baseline and the named
                                  extension identified from the modes of n_min <= n <= n_max only,
                                  every mode predicted; n_max < n_min: not run (3, 6) */
} ema_diagnose_config;

EMA_API void ema_diagnose_config_default(ema_diagnose_config *cfg);

/* Evidence from FRFs (optional). */
typedef struct ema_diagnose_frf_evidence {
    int has_rim;               /* 1 if a rim response was found */
    double rim_to_tread_db;    /* RMS over the band of the rim FRFs over that of the tread FRFs
                                  of the same excitations, dB */
    double tread_peak_db[2];   /* largest and smallest tread FRF magnitude at the measured
                                  resonances, dB re 1 (unit of the FRFs) */
    size_t n_resonances;       /* measured modes found within the FRF band */
    size_t n_antiresonances;   /* minima of the tread driving-point-most FRF between resonances */
    double antiresonance_hz[64]; /* their frequencies, Hz */
} ema_diagnose_frf_evidence;

/* FRF evidence from a set and the measured modes (resonances at their frequencies): tread
 * responses are points of part "tread" (or nodes 1..999), rim responses part "rim" (or nodes
 * 201, 2001). Returns EMA_OK, EMA_ENODATA (no tread response). */
EMA_API ema_status ema_diagnose_frf_evidence_compute(const ema_frf_set *set,
                                                     const ema_tire_measured *meas,
                                                     ema_diagnose_frf_evidence *ev,
                                                     ema_error *err);

/* Measured modes for the diagnosis from identified modes (an ema-modes-1 set with a points
 * table): ema_tire_measured_from_modes() without
 * - rim modes: the largest radial motion at a point of part "rim" exceeds the amplitude of the
 *   tread's dominant harmonic (the rim on its mounting, not a mode of a tire family);
 * - when the shapes are mass-normalised and p is not NULL: modes whose modal mass with the
 *   masses of p, (2 pi R if n = 0, else pi R) (m_t W^2 + m_s V^2) with W the tread harmonic's
 *   amplitude and V = W times the sidewall ratio, is outside [0.5, 2] (a family mode of the
 *   model has 1: far from it, the pole is a spurious one of the identification; a member of a
 *   split doublet whose pattern is turned far from the one the shapes were projected on is left
 *   out too).
 * n_left (may be NULL) receives the number left out. Returns as ema_tire_measured_from_modes(). */
EMA_API ema_status ema_diagnose_measured_from_modes(const ema_mode_set *set,
                                                   const ema_tire_params *p,
                                                   ema_tire_measured **out, size_t *n_left,
                                                   ema_error *err);

/* Most parameters a candidate identifies: EI, T, k1, k2, m_s and the effect's. */
#define EMA_DIAGNOSE_MAX_FREE 6

/* Parameter id of a candidate's effect parameter in free_id[] (the others are EMA_TIRE_FIT_*). */
#define EMA_DIAGNOSE_PARAM_EFFECT EMA_TIRE_FIT_N_PARAMS

/* One fitted candidate. */
typedef struct ema_diagnose_candidate {
    ema_tire_effect effect;
    int ok;                    /* 1 if the fit succeeded */
    int n_params;              /* identified parameters (4 + 1 for an extension) */
    double rss;                /* sum of squared relative errors */
    double rms_error_pct, max_error_pct;
    double aicc, bic;
    double cv_rms_error_pct;   /* leave-one-mode-out */
    double effect_value;       /* identified effect parameter (its unit), NaN for the baseline */
    double effect_rel_std;     /* its relative standard error, NaN if not available */
    ema_tire_params params;    /* identified model */
    double *predicted_hz;      /* per measured mode (n_modes) */
    double *error_pct;         /* per measured mode, 100 (model - measured) / measured */
    int vetoed;                /* 1 if the FRF evidence contradicts it */
    /* the identified parameter set */
    int n_free;                /* = n_params */
    int free_id[EMA_DIAGNOSE_MAX_FREE]; /* EMA_TIRE_FIT_* or EMA_DIAGNOSE_PARAM_EFFECT */
    double value[EMA_DIAGNOSE_MAX_FREE];     /* identified value, the parameter's unit */
    double std_error[EMA_DIAGNOSE_MAX_FREE]; /* its standard error, same unit; NaN at a bound
                                                 or when the Jacobian is singular */
    int at_bound[EMA_DIAGNOSE_MAX_FREE];     /* 1: the value is a bound of the fit's box (a
                                                 finding, not an estimate) */
    int effect_at_bound;       /* the effect parameter ended on a bound of its box */
    /* the likelihood */
    double noise_pct;          /* model error tau fitted with the modes' uncertainties, % of
                                  the frequency (0 when the model fits within them) */
    double m2loglik;           /* -2 ln L at the fit (without the constant m ln 2 pi) */
    double max_shift_sigma;    /* largest |f_candidate - f_baseline| / uncertainty over the
                                  measured modes (0 for the baseline) */
    int matters;               /* max_shift_sigma > cfg.matter_sigma */
    double fitted_rms_error_pct; /* RMS over the modes it was fitted to (= rms_error_pct except
                                  in the paper's procedure) */
    size_t n_outside_5pct;     /* measured modes missed by more than 5 % */
} ema_diagnose_candidate;

/* The whole-set check (docs/diagnosis.md, "A tire that is not axisymmetric"). Identification
 * per circumferential wavenumber assumes that every mode lives in one harmonic; an extension that
 * breaks the axisymmetry (nonuniformity, sensor-mass) mixes the harmonics, and the per-wavenumber
 * estimates of the modes it mixes are biased. When the baseline is kept on modes identified per
 * wavenumber and either such an extension ranks first or the baseline leaves a model error beyond
 * the modes' uncertainties, the FRFs are identified again on the whole set (no assumption about
 * the harmonics) and diagnosed; when that diagnosis names an extension that breaks the
 * axisymmetry, it is the result. Plain data. */
typedef struct ema_diagnose_check {
    int ran;                   /* 1: the whole set was identified and diagnosed */
    int adopted;               /* 1: the result is the whole set's diagnosis */
    int reason;                /* 1: an extension that breaks the axisymmetry ranked first per
                                  wavenumber; 2: the baseline left a model error (noise_pct > 0) */
    ema_tire_effect effect;    /* the extension that ranked first per wavenumber */
    size_t first_n_modes;      /* modes of the per-wavenumber table */
    double first_delta_aicc;   /* that extension's AICc minus the baseline's there */
    size_t whole_set_n_modes;  /* modes of the whole set's table */
    double whole_set_delta_aicc; /* AICc minus the baseline's on the whole set, of the candidate
                                  named there (of effect when the baseline is kept there; NaN:
                                  not fitted) */
    ema_tire_effect whole_set_best; /* the candidate the whole set's diagnosis names */
    char note[256];            /* why the check did not run ("" otherwise) */
} ema_diagnose_check;

/* Outcome. Owns everything; ema_diagnose_result_free(). */
typedef struct ema_diagnose_result {
    size_t n_modes;
    ema_tire_measured_mode *modes;  /* copy of the measured table */
    int *member;               /* per mode: 0 the only one of its (family, n), 1 the lower and
                                  2 the upper of a split pair */
    size_t n_split;            /* measured split doublets */
    size_t n_left_out;         /* modes left out: a (family, n) listed three times or n = 0
                                  twice (contradictory classifications), or a folded wavenumber
                                  (n > N_t / 2) that the baseline puts outside the band they were
                                  identified in */
    size_t n_candidates;
    ema_diagnose_candidate *cand;   /* cand[0] is the baseline, then by effect id */
    int best;                  /* index into cand: 0 = the baseline explains the data */
    int runner_up;             /* lowest-AICc extension (index, >= 1; 0 if none) */
    int has_frf;
    ema_diagnose_frf_evidence frf;
    ema_diagnose_config cfg;
    char evidence[4096];       /* one paragraph */
    /* the weights */
    double *uncertainty_pct;   /* per mode: the relative frequency uncertainty used, % */
    int *uncertainty_source;   /* per mode: 0 the default, 1 stated by the mode, 2 raised because
                                  a mode of an aliased wavenumber (N_t - n, N_t + n, ...: the
                                  tread points cannot tell them apart) lies within the mode's
                                  half-power bandwidth, 3 raised because the identification
                                  band's edge cuts its resonance */
    /* split doublets: the nonuniformity candidate's order and angle come from them */
    int split_n;               /* wavenumber of the most split doublet, 0 if none */
    double split_pct;          /* its split, 100 (upper - lower) / mean */
    double split_angle_deg;    /* pattern angle of its lower member (where the tread is heavier),
                                  degrees in [0, 180 / n); NaN if not measured */
    /* the paper's procedure, extended */
    int has_procedure;         /* 1 when it ran */
    size_t procedure_n_fitted; /* modes in its use range */
    ema_diagnose_candidate procedure[2]; /* baseline and the named extension (or, when the
                                  baseline is kept, the best extension), fitted on the use range;
                                  predicted_hz / error_pct over every measured mode */
    ema_tire_damping_result *damping; /* damping laws fitted to the measured damping ratios with
                                  the strain energies of the model named, cand[best]
                                  (ema/tire_damping.h); NULL when it could not be fitted */
    char damping_note[512];    /* why damping is NULL ("" otherwise) */
    ema_diagnose_check check;  /* the whole-set check (zeroed when it was not wanted) */
} ema_diagnose_result;

/* Diagnose meas (classified modes, kept by the caller; a (family, n) listed twice is a split
 * doublet) with optional FRF evidence (NULL: none).
 * Returns EMA_OK, EMA_EINVAL (configuration), EMA_ENODATA (fewer than 7 usable modes),
 * EMA_ENOMEM. */
EMA_API ema_status ema_diagnose_run(const ema_tire_measured *meas,
                                    const ema_diagnose_frf_evidence *frf,
                                    const ema_diagnose_config *cfg, ema_diagnose_result **out,
                                    ema_error *err);

EMA_API void ema_diagnose_result_free(ema_diagnose_result *res);

/* Whether res calls for the whole-set check: the baseline kept, and either the extension of
 * the lowest AICc breaks the axisymmetry (nonuniformity, sensor-mass) and has an AICc below the
 * baseline's (returns 1), or the baseline leaves a model error beyond the modes' uncertainties
 * (returns 2); else 0. Run the check only when res comes from modes identified per wavenumber. */
EMA_API int ema_diagnose_check_wanted(const ema_diagnose_result *res);

/* Settle the check with ws, the diagnosis of the whole set's modes (taken over: kept or freed).
 * When ws names an extension that breaks the axisymmetry, *res is freed and replaced by ws
 * (adopted); otherwise *res stays. Either way the check of the result left in *res records both
 * diagnoses, and its evidence says what was done. */
EMA_API void ema_diagnose_check_settle(ema_diagnose_result **res, ema_diagnose_result *ws);

/* Record in res that the check was wanted but could not run (why: one line, copied). */
EMA_API void ema_diagnose_check_failed(ema_diagnose_result *res, const char *why);

/* Write the result as `ema-diagnosis-1` JSON / a Markdown report, atomically ("-" = stdout).
 * Returns EMA_OK, EMA_EIO, EMA_ENOMEM. */
EMA_API ema_status ema_diagnose_write_json(const char *path, const ema_diagnose_result *res,
                                           ema_error *err);
EMA_API ema_status ema_diagnose_write_md(const char *path, const ema_diagnose_result *res,
                                         ema_error *err);

#endif
