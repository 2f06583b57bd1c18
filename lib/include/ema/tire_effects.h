/* Extensions of the in-plane tire model: the candidate physical effects the paper's model leaves
 * out (distributed sidewall mass, sidewall shear, a flexible rim mounting, Timoshenko tread,
 * tangential tread motion, circumferential non-uniformity, sensor masses), each in the
 * finite-difference model (dense, general DOF layout), in the per-harmonic (DFT) form where the
 * model stays rotationally symmetric, and per harmonic for the continuous model.
 * See docs/tire-model.md, "Extensions".
 *
 * DOFs of the extended finite-difference model, N segments: the tread radial w_i; for
 * tread-rotary-inertia the section rotation psi_i, for tangential-stiffness the tangential
 * displacement u_i (both on the link from segment i to i + 1); the sidewall chain v_{j,i},
 * j = 0..J-1 from the tread down (J = 1 except for sidewall-distributed-mass); for rim-flexibility
 * the rim translations X, Y. Mode sets keep the tread (node 1 + i), the sidewall point the
 * accelerometer sees (node 1001 + i: the middle mass of the chain, j = (J - 1) / 2) and, when
 * the rim moves, the rim's radial motion at 0 degrees (node 2001, = X), all radial. */
#ifndef EMA_TIRE_EFFECTS_H
#define EMA_TIRE_EFFECTS_H

#include <stddef.h>
#include "ema/status.h"
#include "ema/modes.h"
#include "ema/tire.h"

/* Node of the rim's radial motion at 0 degrees in mode sets of a model whose rim moves. */
enum { EMA_TIRE_RIM_NODE = 2001 };

/* Name of an effect ("baseline", "sidewall-distributed-mass", ...), "?" if out of range. */
EMA_API const char *ema_tire_effect_name(ema_tire_effect effect);

/* Parse an effect name (also "none" for the baseline). Returns 0, or -1 if unknown. */
EMA_API int ema_tire_effect_parse(const char *name, ema_tire_effect *effect);

/* Set every extension field of p to its default (the values in parentheses in tire.h);
 * p->effect is left as it is. */
EMA_API void ema_tire_effect_defaults(ema_tire_params *p);

/* Check the fields of the active effect. Returns EMA_OK or EMA_EINVAL naming the field. */
EMA_API ema_status ema_tire_effect_check(const ema_tire_params *p, ema_error *err);

/* 1 if the effect keeps the model rotationally symmetric (DFT path available), else 0
 * (nonuniformity, sensor-mass: dense path only). */
EMA_API int ema_tire_effect_symmetric(ema_tire_effect effect);

/* 1 if p's rim moves (rim-flexibility), so that mode sets have the rim node. */
EMA_API int ema_tire_effect_rim_moves(const ema_tire_params *p);

/* The continuous parameter of an effect that the diagnosis identifies, with its ema-tire-1 key
 * (field name) and a search box in its unit; NULL / -1 for the baseline. */
typedef struct ema_tire_effect_param_info {
    const char *key;        /* field and JSON key, e.g. "tread_shear_stiffness_n" */
    const char *symbol;     /* short symbol, e.g. "kappa_GA" */
    double lower, upper;    /* identification box, > 0 */
    int upper_is_range;     /* 1 if upper is the end of the parameter's own range (the mass
                               spread mu <= 1): a fit there is a result, not a box edge */
} ema_tire_effect_param_info;

/* Information about the identified parameter of effect e; returns NULL for the baseline. */
EMA_API const ema_tire_effect_param_info *ema_tire_effect_param(ema_tire_effect effect);

/* Value of the identified parameter of p's effect / set it (no-op for the baseline). */
EMA_API double ema_tire_effect_param_get(const ema_tire_params *p);
EMA_API void ema_tire_effect_param_set(ema_tire_params *p, double value);

/* Degrees of freedom of the extended finite-difference model of p with n_segments segments. */
EMA_API size_t ema_tire_effect_n_dof(const ema_tire_params *p, int n_segments);

/* Assemble the extended FD model: stiffness K (n_dof x n_dof, column-major, leading dimension
 * ld >= n_dof, N/m, symmetric, fully stored) and the diagonal lumped mass m (n_dof, kg), with the
 * DOF order of the header comment (w, then psi or u, then the chain levels j = 0.., then X, Y).
 * n_dof from ema_tire_effect_n_dof(). Returns EMA_OK, EMA_EINVAL. */
EMA_API ema_status ema_tire_effect_assemble(const ema_tire_params *p, int n_segments, double *K,
                                            size_t ld, double *m, ema_error *err);

/* Frequencies of wavenumber n of the family pair of p's model: f_cos_hz[f] / f_sin_hz[f] for
 * the cos(n theta) and sin(n theta) members (theta from the sensor position at 0 degrees),
 * f = 0 same-direction, 1 opposite-direction. n_segments = 0: continuous model; else the FD
 * model's harmonic symbols. Symmetric effects: exact per-harmonic problem, both members equal.
 * nonuniformity: the Rayleigh quotient of the symmetric model's shapes with the added mass,
 * lambda / (1 + phi^T dM phi), accurate to first order in the added mass. sensor-mass: exact,
 * the cos member the root of the point mass's secular equation over every harmonic of both
 * families (docs/tire-model.md, "Split doublets"), the sin member (a node at 0) the symmetric
 * model's.
 * A family's mode is the lowest of its sign of (tread x sidewall point) whose kinetic energy is
 * at least half tread and sidewall radial motion. Returns EMA_OK, EMA_EINVAL (parameters, n),
 * EMA_ENOMEM (sensor-mass). */
EMA_API ema_status ema_tire_effect_harmonic(const ema_tire_params *p, int n_segments, int n,
                                            double f_cos_hz[2], double f_sin_hz[2],
                                            ema_error *err);

/* Modes of p's (extended) model, as ema_tire_modes() describes them, over the DOFs of the
 * header comment (tread nodes, sidewall nodes, rim node if it moves). Symmetric effects: the
 * per-harmonic path for EMA_TIRE_SOLVER_DFT / _CONTINUOUS, the dense path for _DENSE;
 * nonuniformity and sensor-mass always take the dense path (doublets split; a mode's n is its
 * dominant harmonic). Modes without radial motion (rigid rotation of the tread sections or of
 * the tread on its tangential foundation) are left out.
 * Returns EMA_OK, EMA_EINVAL, EMA_ENOMEM, EMA_ENOCONV. */
EMA_API ema_status ema_tire_effect_modes(const ema_tire_params *p, int n_segments,
                                         ema_tire_solver solver, int max_wavenumber,
                                         ema_mode_set **out, ema_error *err);

#endif
