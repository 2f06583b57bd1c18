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

/* Damping models. */
typedef enum ema_tire_damping {
    EMA_TIRE_DAMPING_RAYLEIGH = 0,  /* C = alpha M + beta K */
    EMA_TIRE_DAMPING_STIFFNESS,     /* C = beta K */
    EMA_TIRE_DAMPING_MODAL          /* a damping ratio per (family, n) from a table, else zeta0 */
} ema_tire_damping;

#define EMA_TIRE_MAX_N 64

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

#endif
