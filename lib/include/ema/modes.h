/* Mode sets: natural frequencies, damping ratios and complex shapes, and the `ema-modes-1` file. */
#ifndef EMA_MODES_H
#define EMA_MODES_H

#include <complex.h>
#include <stddef.h>
#include "ema/status.h"
#include "ema/points.h"

/* One mode. shape has the set's n_dof entries. */
typedef struct ema_mode {
    int index;              /* 1-based position in the set */
    double frequency_hz;    /* undamped natural frequency, Hz */
    double damping_ratio;   /* viscous damping ratio (0.02 = 2 %) */
    double mpc;             /* modal phase collinearity in [0, 1]; NaN if not computed */
    double mpd_deg;         /* mean phase deviation, degrees; NaN if not computed */
    char family[24];        /* "same-direction", "opposite-direction" or "" if unknown */
    int n;                  /* circumferential wavenumber, -1 if unknown */
    double complex *shape;  /* n_dof shape coefficients (owned by the set) */
    double frequency_uncertainty_hz; /* 1-sigma uncertainty of frequency_hz, Hz; NaN if not
                               estimated */
    double damping_uncertainty; /* 1-sigma uncertainty of damping_ratio; NaN if not estimated */
    int contaminated;       /* 1: the mode may be pulled by modes the measurement cannot tell
                               from it (an alias on the ring, rows of FRFs that disagree);
                               0: not found so; -1: not assessed */
} ema_mode;

/* An FRF left out of the identification, and why. */
typedef struct ema_excluded_frf {
    int resp_node, resp_dir; /* response DOF (node, EMA_DIR_*) */
    int ref_node, ref_dir;   /* reference DOF */
    char reason[16];         /* "zero", "constant" or "noise" */
    double roughness;        /* line-to-line roughness against white noise (about 1 at the noise
                                floor, near 0 for a response), NaN if not computed */
    double median_coherence; /* median coherence over the band, NaN if the FRFs had none */
} ema_excluded_frf;

/* A set of modes over the same DOFs. Owns every array; ema_mode_set_alloc / ema_mode_set_free. */
typedef struct ema_mode_set {
    char method[16];        /* "lsce", "plscf", "tire-model", ... */
    char frf_type[16];      /* "accelerance", "mobility", "receptance" or "" */
    double band_hz[2];      /* band the modes were identified in, Hz (0, 0 if not applicable) */
    char scaling[24];       /* "unity-modal-a", "mass-normalised", "unit-max" or "" */
    size_t n_modes;
    size_t n_dof;
    ema_mode *modes;        /* n_modes modes */
    int *dof_node;          /* n_dof node numbers: DOF j of every shape is at node dof_node[j] */
    int *dof_dir;           /* n_dof direction codes (EMA_DIR_*) */
    size_t n_points;        /* entries in points (may be 0) */
    ema_point *points;      /* node geometry (part, angle), may be NULL */
    char route[16];         /* how the modes were identified: "wavenumber" (per circumferential
                               harmonic of a ring), "whole-set", or "" (not recorded) */
    int ring_points;        /* points N of the ring of the wavenumber route, else 0 */
    size_t n_excluded_frfs; /* FRFs left out of the identification */
    ema_excluded_frf *excluded_frfs; /* n_excluded_frfs entries (owned), may be NULL */
    size_t n_excluded_dofs; /* DOFs of the shapes measured only by excluded FRFs: their shape
                               entries are 0 */
    int *excluded_dof_node; /* n_excluded_dofs node numbers (owned), may be NULL */
    int *excluded_dof_dir;  /* n_excluded_dofs direction codes (owned), may be NULL */
} ema_mode_set;

/* Allocate a set of n_modes modes over n_dof DOFs, shapes zeroed, mpc/mpd and uncertainties
 * NaN, n = -1, contaminated = -1, no route and no excluded FRFs or DOFs.
 * Returns EMA_OK, EMA_EINVAL (n_dof == 0), EMA_ENOMEM. n_modes may be 0. */
EMA_API ema_status ema_mode_set_alloc(ema_mode_set **out, size_t n_modes, size_t n_dof,
                                      ema_error *err);

/* Release a set; NULL is a no-op. */
EMA_API void ema_mode_set_free(ema_mode_set *set);

/* Copy the point table into the set. Returns EMA_OK or EMA_ENOMEM. */
EMA_API ema_status ema_mode_set_set_points(ema_mode_set *set, const ema_point *points, size_t n,
                                           ema_error *err);

/* Point of a node in the set's table, or NULL. */
EMA_API const ema_point *ema_mode_set_point(const ema_mode_set *set, int node);

/* Copy the route, ring size and excluded FRFs and DOFs of src into dst (replacing dst's).
 * Returns EMA_OK or EMA_ENOMEM. */
EMA_API ema_status ema_mode_set_copy_provenance(ema_mode_set *dst, const ema_mode_set *src,
                                                ema_error *err);

/* Read an `ema-modes-1` JSON file ("-" is stdin). Errors name the file and the JSON path
 * ("modes.json: modes[3].frequency_hz: expected a number > 0").
 * Returns EMA_OK, EMA_EIO, EMA_EFORMAT, EMA_ENOMEM. */
EMA_API ema_status ema_modes_read(const char *path, ema_mode_set **out, ema_error *err);

/* Write a set as `ema-modes-1` JSON to path ("-" is stdout), atomically (temporary file in the
 * target folder, then rename). Returns EMA_OK, EMA_EIO, EMA_EINVAL (NaN or Inf in a value). */
EMA_API ema_status ema_modes_write(const char *path, const ema_mode_set *set, ema_error *err);

#endif
