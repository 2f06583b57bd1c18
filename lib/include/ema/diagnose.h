/* Diagnosis of the tire model against measured modes: every candidate extension
 * (ema/tire_effects.h) is identified on the measured frequencies with the genetic algorithm and
 * Levenberg-Marquardt of ema/tire_fit.h, scored by per-mode errors, AICc, BIC and a
 * leave-one-mode-out cross-validated error, and named only when it beats the paper's model
 * decisively. See docs/diagnosis.md. */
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
                                  segments, 3..EMA_TIRE_MAX_SEGMENTS */
    int generations;           /* genetic algorithm generations per candidate, >= 1 (100) */
    uint64_t seed;             /* genetic algorithm seed (1) */
    double aicc_margin;        /* a candidate is named only if AICc(candidate) - AICc(baseline)
                                  <= aicc_margin, < 0 (-10) */
    double cv_ratio;           /* ... and its cross-validated RMS error is at most the baseline's
                                  divided by cv_ratio, >= 1 (1.5) */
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
 *   model has 1: far from it, the pole is a spurious one of the identification).
 * n_left (may be NULL) receives the number left out. Returns as ema_tire_measured_from_modes(). */
EMA_API ema_status ema_diagnose_measured_from_modes(const ema_mode_set *set,
                                                   const ema_tire_params *p,
                                                   ema_tire_measured **out, size_t *n_left,
                                                   ema_error *err);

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
} ema_diagnose_candidate;

/* Outcome. Owns everything; ema_diagnose_result_free(). */
typedef struct ema_diagnose_result {
    size_t n_modes;
    ema_tire_measured_mode *modes;  /* copy of the measured table */
    int *member;               /* per mode: 0 the only one of its (family, n), 1 the lower and
                                  2 the upper of a split pair */
    size_t n_split;            /* measured split doublets */
    size_t n_candidates;
    ema_diagnose_candidate *cand;   /* cand[0] is the baseline, then by effect id */
    int best;                  /* index into cand: 0 = the baseline explains the data */
    int runner_up;             /* lowest-AICc extension (index, >= 1; 0 if none) */
    int has_frf;
    ema_diagnose_frf_evidence frf;
    ema_diagnose_config cfg;
    char evidence[4096];       /* one paragraph */
    ema_tire_damping_result *damping; /* damping laws fitted to the measured damping ratios with
                                  the strain energies of the model named, cand[best]
                                  (ema/tire_damping.h); NULL when it could not be fitted */
    char damping_note[512];    /* why damping is NULL ("" otherwise) */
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

/* Write the result as `ema-diagnosis-1` JSON / a Markdown report, atomically ("-" = stdout).
 * Returns EMA_OK, EMA_EIO, EMA_ENOMEM. */
EMA_API ema_status ema_diagnose_write_json(const char *path, const ema_diagnose_result *res,
                                           ema_error *err);
EMA_API ema_status ema_diagnose_write_md(const char *path, const ema_diagnose_result *res,
                                         ema_error *err);

#endif
