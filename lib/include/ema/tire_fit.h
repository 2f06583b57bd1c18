/* Identification of the in-plane tire model's stiffnesses from measured modal frequencies: a
 * seeded real-coded genetic algorithm followed by a Levenberg-Marquardt refinement on
 * log-parameters, standard errors from the Jacobian, and the classification of measured mode
 * shapes into (family, wavenumber). See docs/tire-fit.md. */
#ifndef EMA_TIRE_FIT_H
#define EMA_TIRE_FIT_H

#include <stddef.h>
#include <stdint.h>
#include "ema/status.h"
#include "ema/modes.h"
#include "ema/tire.h"

/* Most parameters either optimiser handles. */
#define EMA_TIRE_FIT_MAX_PAR 8

/* ---------------------------------------------------------------------------------------------
 * Generic optimisers (used by the identification, usable on any small problem).
 * ------------------------------------------------------------------------------------------- */

/* Objective of the genetic algorithm: the value at x (n_par entries), smaller is better. Return a
 * non-finite value (HUGE_VAL, NaN) where the objective cannot be evaluated: such points rank last. */
typedef double (*ema_tire_fit_cost_fn)(const double *x, void *ctx);

/* Residual vector of the least-squares problem: fill r (m_res entries) at x (n_par entries).
 * Return 0 on success, non-zero where the model cannot be evaluated (the step is then rejected). */
typedef int (*ema_tire_fit_residual_fn)(const double *x, double *r, void *ctx);

/* Settings of the genetic algorithm. Start from ema_tire_fit_ga_config_default() (the paper's
 * values). */
typedef struct ema_tire_fit_ga_config {
    int population;          /* individuals, 4..10000 (20) */
    int generations;         /* generations after the initial population, 1..1000000 (300) */
    double generation_gap;   /* fraction of the population replaced by offspring each
                                generation, (0, 1] (0.9: 18 of 20; the best 2 survive) */
    double crossover_rate;   /* probability that a pair of parents is recombined, [0, 1] (0.7) */
    double mutation_rate;    /* probability that a gene of an offspring is mutated, [0, 1] (0.1) */
    double differential_rate; /* probability that an offspring also receives a differential
                                perturbation F (a - b), a, b random members, F in [0.5, 1];
                                [0, 1] (0.5; 0 gives the plain genetic algorithm) */
    uint64_t seed;           /* seed of the generator (PCG32); equal seeds give equal runs */
} ema_tire_fit_ga_config;

/* The paper's settings: 20 individuals, 300 generations, gap 0.9, crossover 0.7, mutation 0.1;
 * differential rate 0.5, seed 1. */
EMA_API ema_tire_fit_ga_config ema_tire_fit_ga_config_default(void);

/* Minimise cost over the box lower[j] <= x[j] <= upper[j] (lower < upper, finite) with a
 * real-coded genetic algorithm: linear-ranking selection by stochastic universal sampling,
 * extended intermediate recombination, breeder-GA mutation, a differential perturbation,
 * offspring replacing the worst individuals (elitist). Deterministic for a given configuration.
 * n_par: 1..EMA_TIRE_FIT_MAX_PAR. x_best (n_par) receives the best point, f_best (may be NULL) its
 * cost. history_best / history_mean (each generations + 1 entries, entry 0 = initial population,
 * may be NULL) receive the best and the mean finite cost of the population per generation.
 * Returns EMA_OK, EMA_EINVAL (configuration or bounds out of range), EMA_ENOMEM, EMA_ENODATA (no
 * point of the run gave a finite cost). */
EMA_API ema_status ema_tire_fit_ga(ema_tire_fit_cost_fn cost, void *ctx, size_t n_par,
                                   const double *lower, const double *upper,
                                   const ema_tire_fit_ga_config *cfg, double *x_best,
                                   double *f_best, double *history_best, double *history_mean,
                                   ema_error *err);

/* Settings of the Levenberg-Marquardt refinement. Start from ema_tire_fit_lm_config_default(). */
typedef struct ema_tire_fit_lm_config {
    int max_iterations;      /* accepted or rejected steps, >= 1 (200) */
    double rtol;             /* stop when a step lowers the residual sum of squares by less than
                                rtol times it, > 0 (1e-14) */
    double xtol;             /* stop when the step is shorter than xtol (1 + |x|), > 0 (1e-12) */
    double diff_step;        /* central-difference step of the numerical Jacobian, in x units,
                                > 0 (1e-6; x are log-parameters: a relative step) */
    double rcond_min;        /* J is singular when s_min / s_max < rcond_min, > 0 (1e-8: a
                                numerical Jacobian is good to about 1e-10 of its norm) */
} ema_tire_fit_lm_config;

EMA_API ema_tire_fit_lm_config ema_tire_fit_lm_config_default(void);

/* Outcome of a least-squares fit. */
typedef struct ema_tire_fit_lm_result {
    double rss;                                  /* residual sum of squares at x */
    int iterations;                              /* steps tried */
    double condition_number;                     /* s_max / s_min of the Jacobian at x (Inf if
                                                    s_min = 0) */
    double std_error[EMA_TIRE_FIT_MAX_PAR];      /* standard error of each x, from
                                                    sigma^2 (J^T J)^-1, sigma^2 = rss / (m - p);
                                                    NaN when m == p or J is singular */
    double covariance[EMA_TIRE_FIT_MAX_PAR * EMA_TIRE_FIT_MAX_PAR]; /* p x p column-major
                                                    covariance of x (NaN as above) */
    int at_bound[EMA_TIRE_FIT_MAX_PAR];          /* ema_tire_fit_lm_bounded: 1 where x ends on a
                                                    bound that the descent would cross; such a
                                                    value is the bound, not an estimate: its
                                                    std_error is NaN and the others are those of
                                                    the remaining parameters (0 when unbounded) */
} ema_tire_fit_lm_result;

/* Minimise sum r_i(x)^2 from x (n_par entries, overwritten by the solution) with
 * Levenberg-Marquardt (Marquardt's diagonal scaling, steps from a QR least-squares solve of the
 * damped system), a central-difference Jacobian, and standard errors from its SVD.
 * m_res >= n_par; n_par 1..EMA_TIRE_FIT_MAX_PAR. res (may be NULL) receives the outcome.
 * Also usable with max_iterations = 0 semantics through ema_tire_fit_lm_errors().
 * Returns EMA_OK, EMA_EINVAL (sizes, configuration, the residual fails at the start),
 * EMA_ENOMEM, EMA_ESINGULAR (J at the solution is rank-deficient or ill-conditioned: x and rss are
 * still set, the standard errors are NaN), EMA_EINTERNAL (LAPACK argument error). */
EMA_API ema_status ema_tire_fit_lm(ema_tire_fit_residual_fn residual, void *ctx, size_t n_par,
                                   size_t m_res, double *x, const ema_tire_fit_lm_config *cfg,
                                   ema_tire_fit_lm_result *res, ema_error *err);

/* ema_tire_fit_lm within the box lower[j] <= x[j] <= upper[j] (finite, lower < upper): the start
 * is projected into the box, each step is taken by the parameters not held at a bound (a
 * parameter on a bound is held while the descent direction points out of the box) and projected
 * onto the box. res->at_bound flags the parameters that end held. Same returns as
 * ema_tire_fit_lm, and EMA_EINVAL for bounds out of range. */
EMA_API ema_status ema_tire_fit_lm_bounded(ema_tire_fit_residual_fn residual, void *ctx,
                                           size_t n_par, size_t m_res, double *x,
                                           const double *lower, const double *upper,
                                           const ema_tire_fit_lm_config *cfg,
                                           ema_tire_fit_lm_result *res, ema_error *err);

/* Standard errors at a given x without moving it (same definitions and returns as
 * ema_tire_fit_lm, iterations = 0). */
EMA_API ema_status ema_tire_fit_lm_errors(ema_tire_fit_residual_fn residual, void *ctx,
                                          size_t n_par, size_t m_res, const double *x,
                                          const ema_tire_fit_lm_config *cfg,
                                          ema_tire_fit_lm_result *res, ema_error *err);

/* ---------------------------------------------------------------------------------------------
 * Measured modes.
 * ------------------------------------------------------------------------------------------- */

/* Mode families of the model (same order as ema_tire_continuous's f_hz[]). */
typedef enum ema_tire_family {
    EMA_TIRE_FAMILY_UNKNOWN = -1,
    EMA_TIRE_FAMILY_SAME = 0,      /* tread and sidewall in phase ("same-direction") */
    EMA_TIRE_FAMILY_OPPOSITE = 1   /* in anti-phase ("opposite-direction") */
} ema_tire_family;

/* Name of a family: "same-direction", "opposite-direction" or "unknown". */
EMA_API const char *ema_tire_family_name(ema_tire_family family);

/* Parse "same-direction" / "opposite-direction" (also "same" / "opposite"); 0 or -1. */
EMA_API int ema_tire_family_parse(const char *name, ema_tire_family *family);

/* One measured mode, classified. */
typedef struct ema_tire_measured_mode {
    int order;               /* 1-based position in the source (table order, mode index) */
    ema_tire_family family;  /* EMA_TIRE_FAMILY_SAME or _OPPOSITE */
    int n;                   /* circumferential wavenumber ("sections"), 0..EMA_TIRE_MAX_N */
    double frequency_hz;     /* natural frequency, Hz, > 0 */
    double damping_ratio;    /* viscous damping ratio (0.0192 = 1.92 %), NaN if not given */
    double frequency_uncertainty_hz; /* standard uncertainty of frequency_hz from the
                                identification, Hz, > 0; NaN if not given (docs/diagnosis.md says
                                what the diagnosis assumes then) */
    int n_tread_points;      /* tread points of the shape it was classified from (they alias
                                wavenumbers n, N - n, N + n ...), 0 if unknown (a table) */
    double pattern_angle_deg; /* orientation phi of its tread pattern cos(n (theta - phi)),
                                degrees in [0, 360 / n) (n > 0), NaN if unknown */
    double band_hz[2];       /* band it was identified in, Hz (the mode set's band_hz); 0, 0 if
                                unknown */
} ema_tire_measured_mode;

/* A table of measured modes. Owns modes; ema_tire_measured_alloc / ema_tire_measured_free. */
typedef struct ema_tire_measured {
    size_t n_modes;
    ema_tire_measured_mode *modes;
} ema_tire_measured;

/* Allocate a table of n_modes entries (family unknown, n = -1, damping, uncertainty and pattern
 * angle NaN, n_tread_points 0, band 0, 0).
 * Returns EMA_OK, EMA_ENOMEM. n_modes may be 0. */
EMA_API ema_status ema_tire_measured_alloc(ema_tire_measured **out, size_t n_modes,
                                           ema_error *err);

/* Release a table; NULL is a no-op. */
EMA_API void ema_tire_measured_free(ema_tire_measured *m);

/* Read measured modes from path ("-" is stdin): either a CSV table with a header naming the
 * columns family, sections, frequency_hz and optionally order, damping_pct and
 * frequency_uncertainty_hz (any order; '#' comments and blank lines skipped; an empty optional
 * field is "not given"), or an `ema-modes-1` file (recognised by a leading '{'), whose modes are
 * classified with ema_tire_mode_classify (modes that cannot be classified are skipped) and whose
 * optional per-mode key frequency_uncertainty_hz is read (ema_tire_measured_read_uncertainty). Errors name the file and line ("m.csv: line 4: frequency_hz \"x\": expected a number
 * > 0"). Returns EMA_OK, EMA_EIO, EMA_EFORMAT, EMA_ENOMEM, EMA_ENODATA (no usable mode). */
EMA_API ema_status ema_tire_measured_read(const char *path, ema_tire_measured **out,
                                          ema_error *err);

/* Read the optional per-mode key frequency_uncertainty_hz (Hz, > 0) of the ema-modes-1 file path
 * into the modes of m whose order is that mode's index; modes without the key keep their value.
 * Returns EMA_OK, EMA_EIO, EMA_EFORMAT (not an ema-modes-1 file, a value that is not a number
 * > 0: the detail names the mode). */
EMA_API ema_status ema_tire_measured_read_uncertainty(ema_tire_measured *m, const char *path,
                                                      ema_error *err);

/* The same from a mode set in memory: each mode's frequency_uncertainty_hz (finite and > 0;
 * others are skipped) into the modes of m whose order is that mode's index. */
EMA_API void ema_tire_measured_uncertainty_from_modes(ema_tire_measured *m,
                                                      const ema_mode_set *set);

/* Outcome of the classification of one mode shape. */
typedef struct ema_tire_classification {
    ema_tire_family family;      /* from the sidewall/tread phase; UNKNOWN if no sidewall DOF
                                    sees the tread's harmonic */
    int n;                       /* dominant circumferential harmonic of the tread, -1 if none */
    double harmonic_fraction;    /* share of the tread shape's energy in harmonic n, [0, 1] */
    double sidewall_ratio;       /* least-squares sidewall / tread amplitude ratio at the
                                    sidewall angles (> 0 in phase, < 0 anti-phase); NaN if none */
    int n_tread;                 /* tread radial DOFs used */
    int n_sidewall;              /* sidewall radial DOFs used */
    double pattern_angle_deg;    /* phi of the tread pattern cos(n (theta - phi)), degrees in
                                    [0, 360 / n); NaN for n = 0 */
} ema_tire_classification;

/* Classify mode k of set from its shape: the shape is rotated to its most real form; the tread
 * radial DOFs (points with part "tread", a finite angle_deg, direction +-radial) give the
 * harmonic n = 0..n_max by a DFT over their angles (n_max <= (n_tread - 1) / 2; pass 0 for that
 * limit); the sidewall radial DOFs (part "sidewall") are compared with the tread harmonic at
 * their angles: in phase = same-direction, anti-phase = opposite-direction.
 * Returns EMA_OK, EMA_EINVAL (k out of range), EMA_ENODATA (fewer than 3 tread DOFs with angles,
 * or a zero tread shape). */
EMA_API ema_status ema_tire_mode_classify(const ema_mode_set *set, size_t k, int n_max,
                                          ema_tire_classification *out, ema_error *err);

/* Smallest share of a mode shape's tread energy in its dominant harmonic for the mode to be
 * used as a measured (family, n) mode: below it the shape mixes harmonics, as identified shapes
 * of modes too close to be resolved do. */
#define EMA_TIRE_MIN_HARMONIC_FRACTION 0.8

/* Classify every mode of set (ema_tire_mode_classify) and write its family and n (or "" and -1)
 * into the mode: modes whose harmonic fraction is below EMA_TIRE_MIN_HARMONIC_FRACTION get none;
 * a mode that cannot be classified from its shape keeps its own family and n. N tread points
 * cannot tell wavenumber n from N - n; both families' frequencies grow with n, so of two modes
 * of one family classified into one n with alike tread patterns (MAC over the tread DOFs > 0.5,
 * unlike the orthogonal members of a doublet), the higher in frequency is given N - n when it
 * lies at or above the family's other modes of n <= N/2 (else it keeps n), and a third none.
 * A mode of n >= 2 more than 1 % out of frequency order against others of its family (n >= 2)
 * gets none, the worst first (docs/tire-fit.md). Returns the number of modes with a family and
 * an n. */
EMA_API size_t ema_tire_modes_classify(ema_mode_set *set);

/* Build a measured table from a mode set, classified as ema_tire_modes_classify() does (modes
 * without a family or n are skipped). Returns EMA_OK, EMA_ENOMEM, EMA_ENODATA (no usable mode). */
EMA_API ema_status ema_tire_measured_from_modes(const ema_mode_set *set, ema_tire_measured **out,
                                                ema_error *err);

/* ---------------------------------------------------------------------------------------------
 * Identification of the model from measured frequencies.
 * ------------------------------------------------------------------------------------------- */

/* Parameters the identification can adjust (bit 1u << id of ema_tire_fit_config.free_mask). */
typedef enum ema_tire_fit_param {
    EMA_TIRE_FIT_EI = 0,   /* bending_stiffness_n_m2 ("EI") */
    EMA_TIRE_FIT_T,        /* tension_n ("T") */
    EMA_TIRE_FIT_K1,       /* k1_n_per_m2 ("k1") */
    EMA_TIRE_FIT_K2,       /* k2_n_per_m2 ("k2") */
    EMA_TIRE_FIT_MT,       /* tread_mass_kg_per_m ("m_t") */
    EMA_TIRE_FIT_MS,       /* sidewall_mass_kg_per_m ("m_s") */
    EMA_TIRE_FIT_N_PARAMS
} ema_tire_fit_param;

/* The default set: the four stiffnesses, masses fixed (frequencies fix only stiffness-to-mass
 * ratios). */
#define EMA_TIRE_FIT_STIFFNESSES                                                                   \
    ((1u << EMA_TIRE_FIT_EI) | (1u << EMA_TIRE_FIT_T) | (1u << EMA_TIRE_FIT_K1) |                 \
     (1u << EMA_TIRE_FIT_K2))

/* Short name ("EI", "T", "k1", "k2", "m_t", "m_s"), or "?" for an unknown id. */
EMA_API const char *ema_tire_fit_param_name(int id);

/* Unit of a parameter ("N m^2", "N", "N/m^2", "kg/m"), or "". */
EMA_API const char *ema_tire_fit_param_unit(int id);

/* Parse a short name or the ema-tire-1 key ("k1" or "k1_n_per_m2"); 0 or -1. */
EMA_API int ema_tire_fit_param_parse(const char *name, int *id);

/* Value of a parameter in p / set it. */
EMA_API double ema_tire_fit_param_get(const ema_tire_params *p, int id);
EMA_API void ema_tire_fit_param_set(ema_tire_params *p, int id, double value);

/* How the identification proceeds. */
typedef enum ema_tire_fit_method {
    EMA_TIRE_FIT_METHOD_GA = 0,  /* genetic algorithm only */
    EMA_TIRE_FIT_METHOD_GA_LM,   /* genetic algorithm, then Levenberg-Marquardt from its best */
    EMA_TIRE_FIT_METHOD_LM       /* Levenberg-Marquardt from the start parameters */
} ema_tire_fit_method;

/* Settings of the identification. Start from ema_tire_fit_config_default(). */
typedef struct ema_tire_fit_config {
    ema_tire_fit_method method;  /* (GA_LM) */
    int use_n_min, use_n_max;    /* the modes of both families with use_n_min <= n <= use_n_max
                                    are fitted, 0 <= min <= max <= EMA_TIRE_MAX_N (3, 6: the
                                    paper's procedure); the others are predicted */
    unsigned free_mask;          /* 1u << EMA_TIRE_FIT_* of each identified parameter
                                    (EMA_TIRE_FIT_STIFFNESSES); the others keep the start value */
    double search_factor;        /* genetic search box of a free parameter without explicit
                                    bounds: start / f .. start * f, log-scaled, > 1 (100) */
    double lower[EMA_TIRE_FIT_N_PARAMS]; /* explicit bounds in the parameter's unit, 0 < lower <
                                    upper; 0 = from search_factor */
    double upper[EMA_TIRE_FIT_N_PARAMS];
    ema_tire_fit_ga_config ga;   /* the paper's genetic algorithm settings */
    ema_tire_fit_lm_config lm;
} ema_tire_fit_config;

EMA_API ema_tire_fit_config ema_tire_fit_config_default(void);

/* Outcome of an identification. Owns its arrays; release with ema_tire_fit_result_free(). */
typedef struct ema_tire_fit_result {
    ema_tire_params params;      /* the start parameters with the identified ones replaced; with
                                    measured damping, EMA_TIRE_DAMPING_MODAL with zeta_same /
                                    zeta_opposite from the table and zeta0 their mean; the model
                                    recorded: continuous (has_model 1) */
    int n_free;                  /* identified parameters */
    int free_id[EMA_TIRE_FIT_N_PARAMS];        /* their ids, ascending */
    double value[EMA_TIRE_FIT_N_PARAMS];       /* identified value of free_id[i], its unit */
    double std_error[EMA_TIRE_FIT_N_PARAMS];   /* standard error of value[i], its unit (first
                                                  order from the log-parameter error); NaN if not
                                                  available */
    double rel_std_error[EMA_TIRE_FIT_N_PARAMS]; /* std_error / value */
    int at_bound[EMA_TIRE_FIT_N_PARAMS];       /* 1 where value[i] ends on a bound of the search
                                                  box (the refinement is bounded by it): the
                                                  value is the bound, not an estimate */
    double correlation[EMA_TIRE_FIT_N_PARAMS * EMA_TIRE_FIT_N_PARAMS]; /* n_free x n_free
                                                  column-major correlation of the estimates */
    double objective;            /* final sum over the fitted modes of ((f_model - f) / f)^2 */
    double objective_ga;         /* the same after the genetic algorithm (NaN for LM only) */
    double condition_number;     /* of the Jacobian at the solution */
    ema_status error_status;     /* EMA_OK, or EMA_ESINGULAR when the standard errors are NaN */
    int lm_iterations;           /* refinement steps tried (0 for GA only) */
    size_t n_used;               /* modes fitted */
    size_t n_modes;              /* entries of the per-mode arrays (= measured table) */
    double *predicted_hz;        /* model frequency of each measured mode, Hz */
    double *predicted_std_hz;    /* standard error of predicted_hz propagated from the
                                    parameter covariance (g^T C g, g = df/dln(parameter)), Hz;
                                    NaN if not available */
    double *error_pct;           /* 100 (predicted - measured) / measured, % */
    int *used;                   /* 1 where the mode was fitted */
    int n_history;               /* entries of the histories: generations + 1 (0 for LM only) */
    double *history_best;        /* best objective of the population per generation */
    double *history_mean;        /* mean finite objective of the population per generation */
} ema_tire_fit_result;

/* Identify the free parameters of start from the measured modes selected by cfg.
 * meas: classified modes (kept by the caller). start: checked with ema_tire_params_check; the
 * fixed parameters and the centre of the search box. out: receives the result, on EMA_OK and on
 * EMA_ESINGULAR (the fit is done but its Jacobian is rank-deficient: std_error NaN).
 * Returns EMA_OK, EMA_EINVAL (configuration, start or bounds out of range, fewer fitted modes than
 * free parameters), EMA_ENODATA (no measured mode in the use range), EMA_ENOMEM, EMA_ESINGULAR. */
EMA_API ema_status ema_tire_fit_identify(const ema_tire_measured *meas,
                                         const ema_tire_params *start,
                                         const ema_tire_fit_config *cfg,
                                         ema_tire_fit_result **out, ema_error *err);

/* Release a result; NULL is a no-op. */
EMA_API void ema_tire_fit_result_free(ema_tire_fit_result *res);

/* Write the convergence history as CSV (generation,best_objective,mean_objective), atomically;
 * "-" is stdout. Returns EMA_OK, EMA_EIO, EMA_ENODATA (no history: LM only). */
EMA_API ema_status ema_tire_fit_history_write(const char *path, const ema_tire_fit_result *res,
                                              ema_error *err);

#endif
