/* The in-plane rigid-elastic-coupled tire model: tread = Euler beam under inflation tension on an
 * elastic foundation, sidewall = two radial springs with a lumped mass, rim fixed.
 * See docs/tire-model.md for the derivation.
 *
 * Equations of motion per unit circumferential length, s = R theta the arc length, w the radial
 * displacement of the tread, v that of the sidewall mass:
 *   m_t w_tt + EI w_ssss - T w_ss + k1 (w - v) = f(s, t)
 *   m_s v_tt + k1 (v - w) + k2 v = 0
 * For w = W cos(n theta), v = V cos(n theta) (kappa = n / R) each wavenumber n gives a 2x2 problem
 *   [EI kappa^4 + T kappa^2 + k1, -k1; -k1, k1 + k2] - omega^2 diag(m_t, m_s).
 * Its lower root is the same-direction family (W and V in phase), its upper root the
 * opposite-direction family (in anti-phase). */
#ifndef EMA_TIRE_H
#define EMA_TIRE_H

#include <stddef.h>
#include "ema/status.h"
#include "ema/frfset.h"
#include "ema/modes.h"

/* Damping models. */
typedef enum ema_tire_damping {
    EMA_TIRE_DAMPING_RAYLEIGH = 0,  /* C = alpha M + beta K */
    EMA_TIRE_DAMPING_STIFFNESS,     /* C = beta K */
    EMA_TIRE_DAMPING_MODAL          /* a damping ratio per (family, n) from a table, else zeta0 */
} ema_tire_damping;

#define EMA_TIRE_MAX_N 64

/* Extensions of the paper's model (docs/tire-model.md, "Extensions"; lib/include/ema/tire_effects.h).
 * One at a time; EMA_TIRE_EFFECT_NONE is the paper's model ("baseline"). */
typedef enum ema_tire_effect {
    EMA_TIRE_EFFECT_NONE = 0,            /* "baseline" */
    EMA_TIRE_EFFECT_SIDEWALL_DISTRIBUTED_MASS, /* "sidewall-distributed-mass" */
    EMA_TIRE_EFFECT_SIDEWALL_SHEAR,      /* "sidewall-shear-coupling" */
    EMA_TIRE_EFFECT_RIM_FLEXIBILITY,     /* "rim-flexibility" */
    EMA_TIRE_EFFECT_TREAD_ROTARY_INERTIA, /* "tread-rotary-inertia" */
    EMA_TIRE_EFFECT_TANGENTIAL,          /* "tangential-stiffness" */
    EMA_TIRE_EFFECT_NONUNIFORMITY,       /* "nonuniformity" */
    EMA_TIRE_EFFECT_SENSOR_MASS,         /* "sensor-mass" */
    EMA_TIRE_EFFECT_COUNT
} ema_tire_effect;

/* How ema_tire_modes() computes the modes (also the model a parameter set was identified
 * with, ema_tire_params.model_solver). */
typedef enum ema_tire_solver {
    EMA_TIRE_SOLVER_DFT = 0,        /* FD model, per-harmonic 2x2 problems (exact, fast) */
    EMA_TIRE_SOLVER_DENSE = 1,      /* FD model, assembled 2N x 2N generalized eigenproblem */
    EMA_TIRE_SOLVER_CONTINUOUS = 2  /* closed form of the continuous model, sampled at the nodes */
} ema_tire_solver;

/* Parameters of the model (an `ema-tire-1` file holds them). All per unit circumferential length
 * of the tread belt unless said otherwise. Start from ema_tire_params_default(). */
typedef struct ema_tire_params {
    /* geometry */
    double outer_diameter_m;        /* outside diameter of the tire, m (GL073A: 1.320) */
    double section_width_m;         /* section width b, m (GL073A: 0.438) */
    double belt_radius_m;           /* tread-belt radius R, m, > 0 */
    double pressure_pa;             /* inflation pressure p, Pa (GL073A: 790e3) */
    /* structure */
    double tread_mass_kg_per_m;     /* m_t, kg/m, > 0 */
    double bending_stiffness_n_m2;  /* EI of the tread belt, N m^2, >= 0 */
    double tension_n;               /* T, N, >= 0 (about p b R) */
    double k1_n_per_m2;             /* tread to sidewall mass radial stiffness, N/m per m, > 0 */
    double sidewall_mass_kg_per_m;  /* m_s, kg/m, > 0 */
    double k2_n_per_m2;             /* sidewall mass to rim radial stiffness, N/m per m, > 0 */
    /* damping */
    ema_tire_damping damping;
    double alpha_per_s;             /* Rayleigh mass coefficient, 1/s, >= 0 */
    double beta_s;                  /* Rayleigh / stiffness coefficient, s, >= 0 */
    double zeta0;                   /* modal damping ratio where no table entry applies, >= 0 */
    double zeta_same[EMA_TIRE_MAX_N + 1];     /* per-n damping ratio of the same-direction family
                                                 (EMA_TIRE_DAMPING_MODAL; < 0 = not given) */
    double zeta_opposite[EMA_TIRE_MAX_N + 1]; /* same for the opposite-direction family */
    /* extension (only the fields of the active effect are used and checked; defaults from
     * ema_tire_params_default(); see docs/tire-model.md, "Extensions") */
    ema_tire_effect effect;               /* EMA_TIRE_EFFECT_NONE: the paper's model */
    int sidewall_chain_masses;            /* J, masses of the radial sidewall chain, odd, 3..15 (5) */
    double sidewall_mass_spread;          /* share of m_s spread evenly over the chain, the rest
                                             lumped at its middle mass, (0, 1] (1) */
    double sidewall_shear_n;              /* circumferential shear stiffness G_s between
                                             neighbouring sidewall masses, N, >= 0 (2e4) */
    double rim_mass_kg;                   /* mass of the rigid rim ring, kg, > 0 (60) */
    double hub_stiffness_n_per_m;         /* translational stiffness of the hub mounting, N/m,
                                             > 0 (3e7) */
    double tread_gyration_radius_m;       /* radius of gyration r_g of the tread section
                                             (rotary inertia m_t r_g^2), m, > 0 (0.015) */
    double tread_shear_stiffness_n;       /* kappa G A of the tread section, N, > 0 (5e4) */
    double membrane_stiffness_n;          /* EA of the belt (hoop extension), N, > 0 (5e7) */
    double tangential_stiffness_n_per_m2; /* tangential foundation k_t, N/m^2, >= 0 (1e6) */
    double nonuniformity_amplitude;       /* a: tread mass m_t (1 + a cos(k theta)), [0, 1) (0.05) */
    int nonuniformity_order;              /* k, 1..EMA_TIRE_MAX_N (2) */
    double sensor_mass_kg;                /* accelerometer mass on tread and sidewall at 0 deg, kg,
                                             >= 0 (0.5) */
    double nonuniformity_angle_deg;       /* theta_0 of the non-uniform mass
                                             m_t (1 + a cos(k (theta - theta_0))), degrees,
                                             finite (0) */
    /* the model the parameters were identified with (ema-tire-1 "model" object), so that
     * predictions use it unless told otherwise */
    int has_model;                        /* 1 if recorded (ema tire fit records it), else 0 */
    ema_tire_solver model_solver;         /* EMA_TIRE_SOLVER_CONTINUOUS: the closed form; _DFT or
                                             _DENSE: the finite differences of model_segments */
    int model_segments;                   /* N of the FD model, 3..EMA_TIRE_MAX_SEGMENTS_DFT;
                                             0 for the continuous model */
} ema_tire_params;

/* Fill p with the reference GL073A 16.00R20 values at 790 kPa (see docs/tire-model.md). */
EMA_API void ema_tire_params_default(ema_tire_params *p);

/* Check every parameter against its range. Returns EMA_OK or EMA_EINVAL with a detail naming the
 * parameter ("k1_n_per_m2 = -3: expected > 0"). */
EMA_API ema_status ema_tire_params_check(const ema_tire_params *p, ema_error *err);

/* Closed-form modes of wavenumber n >= 0 of the continuous model.
 * f_hz[0] / f_hz[1]: undamped natural frequencies of the same-direction (lower) and
 * opposite-direction (upper) modes, Hz. ratio[0] / ratio[1]: sidewall-to-tread amplitude ratio
 * V/W of each (positive for same-direction, negative for opposite-direction); ratio may be NULL.
 * Returns EMA_OK or EMA_EINVAL (parameters out of range, n < 0). */
EMA_API ema_status ema_tire_continuous(const ema_tire_params *p, int n, double f_hz[2],
                                       double ratio[2], ema_error *err);

/* Read / write an `ema-tire-1` JSON file ("-" is stdin/stdout); writing is atomic.
 * Reading checks ranges (EMA_EINVAL) and format (EMA_EFORMAT); details name file and key. */
EMA_API ema_status ema_tire_params_read(const char *path, ema_tire_params *p, ema_error *err);
EMA_API ema_status ema_tire_params_write(const char *path, const ema_tire_params *p,
                                         ema_error *err);

/* ---- Finite-difference model (lib/src/tire_fd.c) ----
 * The tread is cut into N segments of length ds = 2 pi R / N around the circumference; segment i
 * sits at angle 360 i / N degrees. DOF i (0..N-1) is the radial displacement w_i of tread segment
 * i, DOF N + i that of sidewall mass i, v_i. Bending uses the curvature
 * (w_{i-1} - 2 w_i + w_{i+1}) / ds^2 at every segment, tension the slope (w_{i+1} - w_i) / ds of
 * every link, both periodic; masses are lumped (diagonal M). With uniform values the stiffness is
 *   K_ww = ds [EI C4 / ds^4 + T C2 / ds^2 + k1 I],  K_wv = -k1 ds I,  K_vv = (k1 + k2) ds I,
 * C2 = circulant(-1, 2, -1), C4 = C2^2, so the harmonic n has the symbols
 * (2 - 2 cos(2 pi n / N)) / ds^2 in place of kappa^2 and its square in place of kappa^4. */

/* A finite-difference model with per-segment values, so that non-uniform mass and stiffness
 * (sensor masses, a stiff splice) can be represented. Plain data: every array has n_segments
 * entries and is owned by the struct; ema_tire_fd_alloc() fills it uniformly from parameters,
 * the caller may then change entries; release with ema_tire_fd_free(). */
typedef struct ema_tire_fd {
    int n_segments;                   /* N, >= 3 */
    double segment_length_m;          /* ds = 2 pi R / N, m */
    double *tread_mass_kg;            /* lumped tread mass of segment i, kg, > 0 (m_t ds) */
    double *sidewall_mass_kg;         /* lumped sidewall mass i, kg, > 0 (m_s ds) */
    double *bending_stiffness_n_m2;   /* EI at segment i (its curvature term), N m^2, >= 0 */
    double *tension_n;                /* T on the link from segment i to i + 1 (mod N), N, >= 0 */
    double *k1_n_per_m;               /* spring tread i - sidewall mass i, N/m, > 0 (k1 ds) */
    double *k2_n_per_m;               /* spring sidewall mass i - rim, N/m, > 0 (k2 ds) */
    ema_tire_params params;           /* the parameters it came from: damping model, R */
} ema_tire_fd;

/* Allocate a uniform model of n_segments segments from p.
 * Returns EMA_OK, EMA_EINVAL (p out of range, n_segments < 3), EMA_ENOMEM. */
EMA_API ema_status ema_tire_fd_alloc(const ema_tire_params *p, int n_segments, ema_tire_fd **out,
                                     ema_error *err);

/* Release a model; NULL is a no-op. */
EMA_API void ema_tire_fd_free(ema_tire_fd *fd);

/* Check every per-segment value (detail names it: "k1_n_per_m[3] = 0: expected > 0"). */
EMA_API ema_status ema_tire_fd_check(const ema_tire_fd *fd, ema_error *err);

/* Assemble the stiffness K (2N x 2N, column-major, leading dimension ld >= 2N, N/m, fully
 * stored, symmetric) and the diagonal of the lumped mass matrix m (2N entries, kg).
 * Returns EMA_OK, EMA_EINVAL (bad model or ld). */
EMA_API ema_status ema_tire_fd_assemble(const ema_tire_fd *fd, double *K, size_t ld, double *m,
                                        ema_error *err);

/* Undamped frequencies of harmonic n (0 <= n <= N/2) of the uniform FD model with parameters p,
 * from the stencil symbols (block-circulant structure, exact): f_hz[0] same-direction,
 * f_hz[1] opposite-direction; ratio[0..1] = V/W or NULL. */
EMA_API ema_status ema_tire_fd_harmonic(const ema_tire_params *p, int n_segments, int n,
                                        double f_hz[2], double ratio[2], ema_error *err);

/* The whole spectrum of the uniform FD model by the DFT path: f_same_hz[n] and f_opposite_hz[n]
 * for n = 0..N/2 (arrays of N/2 + 1 entries, caller-owned). Any N >= 3. */
EMA_API ema_status ema_tire_fd_spectrum(const ema_tire_params *p, int n_segments,
                                        double *f_same_hz, double *f_opposite_hz, ema_error *err);

/* Node numbers: tread segment i is node 1 + i, sidewall mass i node 1001 + i (models of up to
 * 1000 segments; above, ema_tire_sidewall_node0()). EMA_TIRE_MAX_SEGMENTS is the limit of the
 * dense path (a 2N x 2N eigenproblem); the per-harmonic paths (DFT, continuous) go to
 * EMA_TIRE_MAX_SEGMENTS_DFT, their mode sets as far as the shapes fit in memory
 * (EMA_TIRE_MAX_SHAPE_BYTES). */
enum { EMA_TIRE_TREAD_NODE0 = 1, EMA_TIRE_SIDEWALL_NODE0 = 1001, EMA_TIRE_MAX_SEGMENTS = 1000,
       EMA_TIRE_MAX_SEGMENTS_DFT = 1000000 };

/* Largest storage of the shapes of one mode set, bytes (n_modes x n_dof complex values). */
#define EMA_TIRE_MAX_SHAPE_BYTES (4.0 * 1024 * 1024 * 1024)

/* First node of the sidewall masses of a model of n_segments segments: 1001 up to 1000
 * segments, else 10^d + 1 with 10^d the smallest power of ten above n_segments (10001 up to
 * 9999 segments, ...), so that tread and sidewall nodes never meet. */
EMA_API int ema_tire_sidewall_node0(int n_segments);

/* Node of the rim's radial motion in mode sets of a model whose rim moves: 2001 up to 1000
 * segments, else 2 (ema_tire_sidewall_node0() - 1) + 1. */
EMA_API int ema_tire_rim_node(int n_segments);

/* Largest segment count solver accepts: EMA_TIRE_MAX_SEGMENTS for the dense path,
 * EMA_TIRE_MAX_SEGMENTS_DFT for the DFT and continuous paths. */
EMA_API int ema_tire_max_segments(ema_tire_solver solver);

/* Name of a solver ("dft", "dense", "continuous"), "?" if out of range; parse one (0 or -1). */
EMA_API const char *ema_tire_solver_name(ema_tire_solver solver);
EMA_API int ema_tire_solver_parse(const char *name, ema_tire_solver *solver);

/* Modes of the model with n_segments segments and wavenumbers 0..max_wavenumber (-1: all,
 * N/2), sorted by frequency; a doublet (0 < n < N/2) gives two modes, cos(n theta) first, then
 * sin(n theta), oriented so that the tread's projection on that pattern is positive; n = 0 and
 * n = N/2 give one. Each mode has family, n, the damping ratio of the damping model, and a real
 * shape over the 2N DOFs (tread nodes 1.., sidewall nodes 1001.., radial) normalised to
 * phi^T M phi = 1 with M the lumped masses in kg ("mass-normalised"); the set has the points
 * table (part, angle). The continuous solver samples its closed-form shapes at the same nodes
 * and normalises them with the same M. out: new set, free with ema_mode_set_free().
 * Returns EMA_OK, EMA_EINVAL (p out of range, n_segments < 3 or above
 * ema_tire_max_segments(solver), max_wavenumber > N/2, shapes larger than
 * EMA_TIRE_MAX_SHAPE_BYTES), EMA_ENOMEM, EMA_ENOCONV (eigensolver). */
EMA_API ema_status ema_tire_modes(const ema_tire_params *p, int n_segments, ema_tire_solver solver,
                                  int max_wavenumber, ema_mode_set **out, ema_error *err);

/* Modes of a general (possibly non-uniform) FD model by the dense eigenproblem; family from the
 * sign of sum w_i v_i, n from the dominant harmonic of the tread shape. Degenerate pairs are
 * oriented as in ema_tire_modes(). Same returns as ema_tire_modes(). */
EMA_API ema_status ema_tire_fd_modes(const ema_tire_fd *fd, int max_wavenumber,
                                     ema_mode_set **out, ema_error *err);

/* Damping ratio the damping model of p gives a mode of the family (0 same-direction,
 * 1 opposite-direction), wavenumber n and natural frequency f_hz. */
EMA_API double ema_tire_damping_ratio(const ema_tire_params *p, int family, int n, double f_hz);

/* How ema_tire_frf() computes transfer functions. */
typedef enum ema_tire_frf_method {
    EMA_TIRE_FRF_MODAL = 0,  /* modal superposition over all 2N modes */
    EMA_TIRE_FRF_DIRECT = 1  /* complex dense solve of (K + i omega C - omega^2 M) x = f */
} ema_tire_frf_method;

/* What ema_tire_frf() computes: every (excitation, response) pair. An angle maps to the nearest
 * segment, round(angle N / 360) mod N. */
typedef struct ema_tire_frf_config {
    size_t n_excite;             /* excitation points, >= 1 */
    const double *excite_deg;    /* tread angles of the 1 N radial point forces, degrees */
    size_t n_resp;               /* response points, >= 1 */
    const double *resp_deg;      /* response angles, degrees */
    const int *resp_sidewall;    /* per response: 1 = sidewall mass, 0 = tread; NULL = tread */
    double f0_hz;                /* first line, Hz, >= 0 */
    double df_hz;                /* line spacing, Hz, > 0 */
    size_t n_freq;               /* lines, >= 1 */
    ema_frf_type type;           /* response quantity (accelerance by default) */
    ema_tire_frf_method method;
} ema_tire_frf_config;

/* Defaults: no points, 0..400 Hz by 0.25 Hz, accelerance, modal superposition. */
EMA_API void ema_tire_frf_config_default(ema_tire_frf_config *cfg);

/* Transfer functions of the FD model fd: FRF e * n_resp + r is response r over excitation e.
 * Damping: C = alpha M + beta K (Rayleigh / stiffness) or, for modal damping,
 * C = M Phi diag(2 zeta_r omega_r) Phi^T M, so both methods describe the same system.
 * The set has nodes, radial directions and the points used; no coherence.
 * Returns EMA_OK, EMA_EINVAL (bad config or model), EMA_ENOMEM, EMA_ENOCONV, EMA_ESINGULAR. */
EMA_API ema_status ema_tire_frf(const ema_tire_fd *fd, const ema_tire_frf_config *cfg,
                                ema_frf_set **out, ema_error *err);

#endif
