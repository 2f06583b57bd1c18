/* Modal Assurance Criterion: MAC of complex shapes, AutoMAC, cross-MAC between two mode sets with
 * DOFs matched by node or by geometry, doublet subspaces of axisymmetric structures, one-to-one
 * pairing (Hungarian method) and COMAC. See docs/mac.md. */
#ifndef EMA_MAC_H
#define EMA_MAC_H

#include <complex.h>
#include <stddef.h>
#include "ema/status.h"
#include "ema/modes.h"

/* MAC of two complex vectors of length n: |a^H b|^2 / ((a^H a)(b^H b)), in [0, 1].
 * Invariant to a complex scale factor of either vector. NaN if either vector is zero. */
EMA_API double ema_mac_value(const double complex *a, const double complex *b, size_t n);

/* MAC of a with the two-dimensional subspace span{b1, b2} (a doublet): |P a|^2 / |a|^2 with P the
 * orthogonal projector onto the span, in [0, 1]. It does not depend on which basis of the span an
 * eigensolver returned. If b1 and b2 are collinear (or one is zero) it is the MAC with the other.
 * NaN if a is zero or both b are zero. proj: if not NULL, receives the n values of P a. */
EMA_API double ema_mac_subspace(const double complex *a, const double complex *b1,
                                const double complex *b2, size_t n, double complex *proj);

/* How the DOFs of two sets are put in correspondence. */
typedef enum ema_mac_match {
    EMA_MAC_MATCH_AUTO = 0, /* geometry when both sets have a part and angle for every DOF,
                               else node */
    EMA_MAC_MATCH_NODE,     /* same node number and direction axis */
    EMA_MAC_MATCH_GEOMETRY  /* same part and direction axis, nearest angle within angle_tol_deg */
} ema_mac_match;

/* Settings of ema_mac_compute(). Start from ema_mac_config_default(). */
typedef struct ema_mac_config {
    ema_mac_match match;     /* DOF correspondence, default EMA_MAC_MATCH_AUTO */
    double angle_tol_deg;    /* geometry matching: largest angle between matched points, degrees,
                                > 0 (default 5) */
    const char *parts;       /* comma-separated part names whose DOFs are used ("tread,rim"), or
                                NULL / "" for all; needs a points table */
    double threshold;        /* a pair with a MAC below this is flagged, in [0, 1] (default 0.8) */
    int doublets;            /* non-zero (default): a mode in a doublet that is not resolved
                                apart (ema_mac_doublets) is compared through the doublet's
                                two-dimensional subspace */
    double doublet_rel_tol;  /* a doublet is not resolved when its frequencies differ by at most
                                this fraction of their mean (or, with family and n, by at most
                                the half-power bandwidth); default 0.002 */
} ema_mac_config;

/* Fill c with the defaults above. */
EMA_API void ema_mac_config_default(ema_mac_config *c);

/* One pair of the one-to-one pairing. */
typedef struct ema_mac_pair {
    size_t a, b;             /* 0-based positions of the modes in set A and set B */
    int index_a, index_b;    /* their `index` fields */
    double f_a_hz, f_b_hz;   /* their frequencies, Hz */
    double df_pct;           /* 100 (f_b - f_a) / f_a, percent */
    double mac;              /* MAC of the pair (subspace MAC for a doublet) */
    int below;               /* non-zero if mac < threshold */
    int doublet;             /* non-zero if the value is a subspace MAC */
} ema_mac_pair;

/* Result of ema_mac_compute(). Owns every array; release with ema_mac_result_free(). */
typedef struct ema_mac_result {
    size_t n_a, n_b;         /* modes in A (rows) and B (columns); AutoMAC: n_b = n_a */
    double *mac;             /* n_a x n_b values in [0, 1], column-major: mac[i + j * n_a] */
    int *doublet_a;          /* n_a: position in A of the doublet partner of mode i, or -1 */
    int *doublet_b;          /* n_b: same for B */
    size_t n_dof;            /* DOFs used (after matching and part selection) */
    int *dof_node_a;         /* n_dof node numbers in A */
    int *dof_node_b;         /* n_dof node numbers in B (equal to dof_node_a for AutoMAC) */
    int *dof_dir;            /* n_dof direction codes of A */
    size_t n_pairs;          /* min(n_a, n_b) for a cross-MAC, 0 for AutoMAC */
    ema_mac_pair *pairs;     /* n_pairs pairs in increasing order of a */
    double *comac;           /* n_dof COMAC values over the pairs (NULL for AutoMAC) */
    ema_mac_match match;     /* the correspondence actually used */
} ema_mac_result;

/* MAC matrix of set a against set b (b NULL: the AutoMAC of a, without doublet handling),
 * the pairing that maximises the sum of the paired MAC values, and COMAC.
 * cfg: NULL for the defaults. out: receives the result.
 * Returns EMA_OK, EMA_EINVAL (an empty set, config out of range, parts without points),
 * EMA_ENODATA (fewer than 2 common DOFs: the detail says how they were matched), EMA_ENOMEM. */
EMA_API ema_status ema_mac_compute(const ema_mode_set *a, const ema_mode_set *b,
                                   const ema_mac_config *cfg, ema_mac_result **out,
                                   ema_error *err);

/* Release a result; NULL is a no-op. */
EMA_API void ema_mac_result_free(ema_mac_result *r);

/* Write the MAC matrix of a result as CSV through a temporary file (the layout of `ema mac -o`):
 * a header "f_a_hz\f_b_hz" then the frequencies of B (Hz, %.6g), one row per mode of A starting
 * with its frequency, values with 6 decimals, an empty field where the MAC is undefined.
 * path: output file, "-" = stdout. a, b: the sets the result was computed from (for an AutoMAC
 * b = a); r->n_a and r->n_b modes of them are used. Returns EMA_OK or EMA_EIO (detail names path). */
EMA_API ema_status ema_mac_write_csv(const char *path, const ema_mode_set *a,
                                     const ema_mode_set *b, const ema_mac_result *r,
                                     ema_error *err);

/* Write the pair table of r as CSV: index_a,f_a_hz,index_b,f_b_hz,df_pct,mac,below_threshold,
 * doublet, one line per pair; an empty mac field where the MAC is undefined. path: output file,
 * "-" = stdout; written atomically. Returns EMA_OK or EMA_EIO (detail names path). */
EMA_API ema_status ema_mac_write_pairs_csv(const char *path, const ema_mac_result *r,
                                           ema_error *err);

/* Doublets of a set that are not resolved apart: partner[k] receives the position of the mode
 * that forms such a doublet with mode k, or -1. Two modes with the same family (non-empty) and the
 * same n >= 1 form one when their frequency gap is at most rel_tol times their mean or at most
 * their half-power bandwidth, zeta_1 f_1 + zeta_2 f_2 (a split pair further apart is resolved:
 * its modes are compared one by one); modes whose family or n is unknown form one when their
 * frequencies differ by at most rel_tol times their mean (closest pairs first) and they do not
 * both carry an n (from a wavenumber split, ema/wavenumber.h) that differs. partner: n_modes
 * entries. */
EMA_API void ema_mac_doublets(const ema_mode_set *s, double rel_tol, int *partner);

/* One-to-one assignment maximising the sum of score[i + j * n_rows] over the assigned pairs
 * (Hungarian method, O(n^3)); rectangular matrices assign min(n_rows, n_cols) pairs.
 * col_of_row: n_rows entries, receives the column of each row or -1 (more rows than columns).
 * Scores must be finite. Returns EMA_OK, EMA_EINVAL (empty or non-finite), EMA_ENOMEM. */
EMA_API ema_status ema_mac_assign(const double *score, size_t n_rows, size_t n_cols,
                                  long *col_of_row, ema_error *err);

#endif
