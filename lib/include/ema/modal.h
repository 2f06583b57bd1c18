/* Modal parameter identification from FRF sets: poles by LSCE (time domain) or pLSCF (frequency
 * domain) over a range of model orders, the stabilization diagram, automatic or manual pole
 * selection, mode shapes by LSFD, and FRF synthesis from modes. See docs/modal.md. */
#ifndef EMA_MODAL_H
#define EMA_MODAL_H

#include <complex.h>
#include <stddef.h>
#include "ema/status.h"
#include "ema/frfset.h"
#include "ema/modes.h"

/* Stability class of a pole against the previous model order. */
typedef enum ema_pole_class {
    EMA_POLE_NEW = 0,       /* no pole of the previous order within the frequency tolerance */
    EMA_POLE_FREQ = 1,      /* frequency stable */
    EMA_POLE_FREQ_DAMP = 2, /* frequency and damping stable */
    EMA_POLE_STABLE = 3     /* frequency, damping and vector (MAC) stable */
} ema_pole_class;

/* Settings of pole estimation and stabilization. Start from ema_modal_config_default(). */
typedef struct ema_modal_config {
    double band_hz[2];      /* analysis band [lo, hi], Hz; {0, 0} = the whole set. Lines at 0 Hz
                               are never used. At least 8 lines must fall inside. */
    int order_min;          /* lowest model order, >= 1 (default 2) */
    int order_max;          /* highest model order, >= order_min (default 60). The order is the
                               number of complex poles of the scalar model (LSCE: n_ref times that
                               in the polyreference model; pLSCF: the denominator degree). */
    int order_step;         /* step between orders, >= 1 (default 1) */
    double ir_fraction;     /* LSCE: fraction of the band's impulse response used, counted from
                               its start, in (0, 1] (default 0.5: the circularly wrapped tail is
                               left out) */
    int ir_skip;            /* LSCE: first impulse-response samples left out, >= 0 (default 6:
                               they hold the band-limited residual terms and the band-edge
                               truncation, which decays as 1/n; docs/modal.md) */
    int max_virtual;        /* FRFs are compressed to at most this many principal (virtual) FRFs
                               by an SVD before the least-squares problem, >= 1 (default 24);
                               the common-denominator problem is invariant under that unitary
                               mixing, only the weakest components are dropped */
    int polyreference;      /* LSCE: 1 (default) = matrix coefficients over the references when
                               the FRFs form a complete responses x references grid with more
                               than one of each; 0 = scalar common denominator always */
    double max_damping;     /* poles with a damping ratio above this are not physical (0.25) */
    double tol_freq;        /* stabilization: relative frequency tolerance (default 0.01) */
    double tol_damp;        /* stabilization: relative damping tolerance (default 0.05) */
    double tol_mac;         /* stabilization: minimum MAC of the mode vectors (default 0.98) */
    int plscf_dimension;    /* pLSCF with polyreference and a complete responses x references
                               grid (more than one of each): which side is the matrix
                               dimension m, one of EMA_PLSCF_DIM_* (default LARGER) */
    int plscf_weighting;    /* pLSCF: EMA_PLSCF_WEIGHT_UNIT (default) or
                               EMA_PLSCF_WEIGHT_COHERENCE (1/variance from the coherence, when
                               the set carries it; unit otherwise) */
    int plscf_clear_diagram; /* pLSCF basis: 0 (default) z = exp(+i w dt) with A_p = I (the
                               more accurate poles; computational poles are mostly stable and
                               left to the MAC criterion and the clustering); 1 = z =
                               exp(-i w dt) with A_p = I, where computational poles come out
                               unstable (a clear diagram) but the poles measured less accurate
                               (docs/modal.md) */
} ema_modal_config;

/* pLSCF matrix dimension: by reciprocity (H_ij = H_ji) either side of the grid can play the
 * references; the other side gives the outputs. */
enum {
    EMA_PLSCF_DIM_LARGER = 0,    /* the larger side (a roving hammer: the hammer points) */
    EMA_PLSCF_DIM_SMALLER = 1,   /* the smaller side (as LSCE) */
    EMA_PLSCF_DIM_REFERENCES = 2 /* the references as measured */
};

/* pLSCF weighting of the equation errors per output and line. */
enum { EMA_PLSCF_WEIGHT_UNIT = 0, EMA_PLSCF_WEIGHT_COHERENCE = 1 };

/* Defaults of the fields above. */
EMA_API ema_modal_config ema_modal_config_default(void);

/* One physical pole of one model order in a stabilization diagram. */
typedef struct ema_pole {
    int order;               /* model order */
    double frequency_hz;     /* undamped natural frequency |lambda|/(2 pi), Hz, window removed */
    double damping_ratio;    /* -Re(lambda)/|lambda|, exponential-window damping removed */
    double complex lambda;   /* pole of the data as measured (window damping included), rad/s;
                                Im > 0. This is the pole LSFD fits the measured FRFs with. */
    int cls;                 /* ema_pole_class against the previous order */
    double mac_prev;         /* MAC with the matched pole of the previous order, NaN if none */
    int harmonic;            /* 0, or from ema_wavenumber_modes(): 1 + n for the harmonic
                                cos(n theta), -(1 + n) for sin(n theta) */
} ema_pole;

/* Stabilization diagram: the physical poles of every order. Plain data; owns its arrays;
 * release with ema_stab_diagram_free(). */
typedef struct ema_stab_diagram {
    char method[16];         /* "lsce" or "plscf" */
    double band_hz[2];       /* band actually used (first and last line), Hz */
    int order_min, order_max, order_step;
    size_t n_orders;         /* orders computed */
    size_t n_poles;
    ema_pole *poles;         /* n_poles poles, by order then frequency */
    size_t vec_len;          /* length of each pole's mode vector (virtual FRFs x references) */
    double complex *vectors; /* n_poles x vec_len mode vectors (pole i at i * vec_len), used for
                                the MAC criterion; may be NULL when vec_len is 0 */
} ema_stab_diagram;

/* Release a diagram; NULL is a no-op. */
EMA_API void ema_stab_diagram_free(ema_stab_diagram *d);

/* Poles of every model order by the least-squares complex exponential method: the band's lines
 * are shifted to baseband and inverse transformed with the band's own time step
 * dt = 1/(n_lines df); the early part of the impulse responses of all FRFs enters one
 * least-squares problem predicting each sample from the later ones (QR, one factorisation
 * reused for every order); poles are the roots of the matrix polynomial (the eigenvalues of its
 * companion matrix), shifted back to the band. Poles are classified with ema_stab_classify().
 * Physical poles: damping ratio in (0, max_damping], damped frequency inside the band but not
 * within 1 % of its width from either edge, half-power band f_d -+ |Re lambda|/(2 pi) inside the
 * band. set: the FRFs (not modified). cfg: settings, NULL for the defaults.
 * out: receives the diagram. Returns EMA_OK, EMA_EINVAL (settings or band out of range),
 * EMA_ENOMEM, EMA_ESINGULAR, EMA_ENOCONV, EMA_ENODATA (no physical pole at any order). */
EMA_API ema_status ema_lsce_poles(const ema_frf_set *set, const ema_modal_config *cfg,
                                  ema_stab_diagram **out, ema_error *err);

/* Poles of every model order by the poly-reference least-squares complex frequency-domain
 * method (pLSCF, PolyMAX): the right matrix-fraction model H(w) = B(z) A(z)^-1 with
 * A(z) = sum_j z^j A_j (m x m real, A_p = I), B(z) per output, z = exp(i w dt), the band mapped
 * onto the half circle by band-pass sampling (dt = 1/(2 B'), B' >= the band's width, so that a
 * band from f_lo to f_hi fills [k pi, (k + 1) pi] as far as possible; docs/modal.md). The
 * numerators are eliminated from the real normal equations (reduced normal matrix, per order
 * exactly, built incrementally from the highest order's blocks); poles are the eigenvalues of
 * the block companion matrix, participation factors its left eigenvectors; mode vectors for the
 * MAC criterion are the rank-one residues (outputs x m). The order is the denominator degree p:
 * m p poles. Physical poles and classification as ema_lsce_poles(). set: the FRFs (not
 * modified). cfg: settings, NULL for the defaults (ir_fraction, ir_skip and max_virtual are not
 * used). out: receives the diagram. Returns EMA_OK, EMA_EINVAL (settings or band out of range,
 * too few lines for the order), EMA_ENOMEM, EMA_ENOCONV, EMA_ENODATA (no physical pole). */
EMA_API ema_status ema_plscf_poles(const ema_frf_set *set, const ema_modal_config *cfg,
                                   ema_stab_diagram **out, ema_error *err);

/* Matrix dimension m that ema_plscf_poles() uses for set and cfg (NULL: defaults): the chosen
 * side of a complete responses x references grid, else 1. */
EMA_API size_t ema_plscf_dimension(const ema_frf_set *set, const ema_modal_config *cfg);

/* Default highest pLSCF order for set and cfg (NULL: defaults): about 120 poles at the highest
 * order, ceil(120 / m), but at least 12 and at most 60 (m = ema_plscf_dimension()). */
EMA_API int ema_plscf_default_order_max(const ema_frf_set *set, const ema_modal_config *cfg);

/* (Re)classify every pole of d against the previous order with the tolerances of cfg
 * (tol_freq, tol_damp, tol_mac; NULL = defaults). The match is the pole of the previous order
 * nearest in the complex plane (|lambda - lambda_prev|). */
EMA_API void ema_stab_classify(ema_stab_diagram *d, const ema_modal_config *cfg);

/* Write the diagram as CSV: header "order,frequency_hz,damping_ratio,class,mac_prev", one row
 * per pole, class one of new, freq, freq+damp, stable; when a pole carries a harmonic, two more
 * columns "wavenumber,pattern" (n, cos or sin). Atomic. Returns EMA_OK or EMA_EIO. */
EMA_API ema_status ema_stab_write_csv(const ema_stab_diagram *d, const char *path,
                                      ema_error *err);

/* Name of a pole class ("new", "freq", "freq+damp", "stable"). */
EMA_API const char *ema_pole_class_name(int cls);

/* Settings of the automatic pole selection. Start from ema_select_config_default(). */
typedef struct ema_select_config {
    int min_class;          /* lowest class of pole that takes part (default EMA_POLE_FREQ_DAMP) */
    int min_stable;         /* a cluster must hold at least this many poles of class
                               EMA_POLE_STABLE, >= 0 (default 1: persistent noise poles have
                               erratic vectors); when no cluster qualifies, 0 is tried */
    double cluster_tol;     /* a pole joins the cluster whose mean pole is nearest when
                               |lambda - mean| <= cluster_tol |mean| (complex plane: frequency
                               and damping both count), else starts a new one (0.002) */
    double min_fraction;    /* a cluster is a mode when it holds poles of at least this fraction
                               of the orders computed, in (0, 1] (default 0.25) */
} ema_select_config;

/* Defaults of the fields above. */
EMA_API ema_select_config ema_select_config_default(void);

/* Automatic selection: cluster the poles of class >= min_class across orders, keep the clusters
 * present in enough orders and holding min_stable stable poles; each gives one pole, the medians
 * of its poles' real and imaginary parts.
 * lambda: receives a malloc'ed array of *n_out poles (data poles, as ema_pole.lambda), sorted by
 * frequency; free() it. Returns EMA_OK, EMA_ENOMEM, EMA_ENODATA (no cluster). */
EMA_API ema_status ema_stab_select(const ema_stab_diagram *d, const ema_select_config *cfg,
                                   double complex **lambda, size_t *n_out, ema_error *err);

/* Manual selection: for each of the n frequencies (Hz), the pole nearest to it, preferring the
 * highest class, then the highest order, among poles within 5 % of it. lambda: n outputs.
 * Returns EMA_OK or EMA_ENODATA (no pole near freqs_hz[i]: the detail says which). */
EMA_API ema_status ema_stab_pick(const ema_stab_diagram *d, const double *freqs_hz, size_t n,
                                 double complex *lambda, ema_error *err);

/* Least-squares frequency-domain fit of residues for fixed poles, for every FRF of a set.
 * The model, in receptance (the FRF's own quantity is (i w)^q times it, q = 2 accelerance,
 * 1 mobility, 0 receptance; the fit minimises the error in the FRF's own quantity):
 *   H_rec(w) = sum_r [ R_r / (i w - lambda_r) + conj(R_r) / (i w - conj(lambda_r)) ]
 *              + lower / (i w)^2 + upper
 * Plain data, owns its arrays; release with ema_lsfd_result_free(). */
typedef struct ema_lsfd_result {
    size_t n_modes;
    size_t n_frf;
    double band_hz[2];       /* band fitted, Hz */
    double complex *lambda;  /* n_modes data poles, rad/s */
    double complex *residue; /* n_frf x n_modes receptance residues, m/N/s: FRF i, mode r at
                                residue[i + r * n_frf] */
    double *lower;           /* n_frf lower residuals: the term lower/(i w)^2, m/N (rad/s)^2 */
    double *upper;           /* n_frf upper residuals, receptance units (m/N) */
} ema_lsfd_result;

/* Release a result; NULL is a no-op. */
EMA_API void ema_lsfd_result_free(ema_lsfd_result *r);

/* Fit residues (and, when residuals is non-zero, the lower and upper residuals) of the n poles
 * lambda (rad/s, Im > 0, as measured) to every FRF of set over band_hz (NULL or {0,0}: whole set).
 * Returns EMA_OK, EMA_EINVAL (no pole, band too narrow for the unknowns), EMA_ENOMEM,
 * EMA_ESINGULAR. */
EMA_API ema_status ema_lsfd_fit(const ema_frf_set *set, const double *band_hz,
                                const double complex *lambda, size_t n, int residuals,
                                ema_lsfd_result **out, ema_error *err);

/* Mode set from an LSFD result: frequencies and damping (exponential-window damping of the set
 * removed), shapes over the roving DOFs (the responses when there is one reference, the
 * references by reciprocity when there is one response, otherwise the responses of the
 * reference with a driving point or with the most FRFs), mass-normalised
 * (phi_i phi_j = 2 i w_d R_ij) when that reference has a driving-point FRF, else scaled to unit
 * largest coefficient ("unit-max"). MPC and MPD per mode. method: stored in the set. The set's
 * points are copied. Returns EMA_OK, EMA_ENOMEM. */
EMA_API ema_status ema_modal_modes(const ema_frf_set *set, const ema_lsfd_result *fit,
                                   const char *method, ema_mode_set **out, ema_error *err);

/* Modal phase collinearity (0..1) and mean phase deviation (degrees) of a complex vector of
 * n entries. MPC is ((s1 - s2)/(s1 + s2))^2 of the eigenvalues s1 >= s2 of the 2x2 covariance of
 * the real and imaginary parts; MPD is the magnitude-weighted mean angle between each entry and
 * the principal line through 0. */
EMA_API void ema_modal_mpc_mpd(const double complex *v, size_t n, double *mpc, double *mpd_deg);

/* Modal assurance criterion |a^H b|^2 / (a^H a b^H b) of two complex vectors; 0 if either is 0. */
EMA_API double ema_modal_mac(const double complex *a, const double complex *b, size_t n);

/* FRFs synthesised from a mode set for the DOF pairs and the frequency axis of a template set.
 * modes: mass-normalised or unity-modal-a shapes, with the template's response and reference
 * DOFs among its DOFs. use: n_modes flags (non-zero = mode used) or NULL for all.
 * lower, upper: per-FRF residuals of the template (as ema_lsfd_result) or NULL for none.
 * The template's exponential-window damping is added to every pole, so that the result compares
 * with the measured (windowed) FRFs. out: a new set of the template's type, axis and DOFs.
 * Returns EMA_OK, EMA_EINVAL (scaling cannot give absolute FRFs), EMA_EDIM (a DOF of the
 * template is missing from the modes: the detail names it), EMA_ENOMEM. */
EMA_API ema_status ema_synth_frf(const ema_mode_set *modes, const int *use,
                                 const ema_frf_set *tmpl, const double *lower,
                                 const double *upper, ema_frf_set **out, ema_error *err);

/* Lower and upper residuals that, added to FRFs synthesised from modes without residuals,
 * fit the measured ones best over band_hz (NULL or {0,0}: all lines but 0 Hz): per FRF, the
 * least-squares lower/(i w)^2 + upper (receptance, times (i w)^q as in ema_lsfd_result) on the
 * misfit measured - synthesised, the modes left as they are. m, s: same axis, count and type.
 * lower, upper: n_frf entries each, caller-owned. Returns EMA_OK, EMA_EDIM, EMA_EINVAL (band),
 * EMA_ESINGULAR (a band too narrow to tell the two apart). */
EMA_API ema_status ema_synth_fit_residuals(const ema_frf_set *m, const ema_frf_set *s,
                                           const double *band_hz, double *lower, double *upper,
                                           ema_error *err);

/* Fit error of a synthesised FRF against a measured one over the lines of band_hz (NULL: all).
 * rel_l2: ||S - M|| / ||M|| (multiply by 100 for %); frac: |M^H S|^2 / (M^H M S^H S).
 * Returns EMA_OK, EMA_EDIM (axes differ), EMA_EINVAL (index or band out of range, M = 0). */
EMA_API ema_status ema_synth_error(const ema_frf_set *measured, const ema_frf_set *synth,
                                   size_t frf, const double *band_hz, double *rel_l2,
                                   double *frac, ema_error *err);

#endif
