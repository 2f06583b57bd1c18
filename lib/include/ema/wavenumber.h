/* Circumferential wavenumber decomposition: FRFs measured over a ring of uniformly spaced points
 * (a roving hammer or a roving accelerometer around a tire) split into one FRF set per spatial
 * harmonic cos(n theta), sin(n theta), and modal identification per harmonic. Modes of an
 * axisymmetric structure that differ only in wavenumber lie in different harmonics, so modes
 * closer in frequency than any estimator separates in the measured FRFs are identified apart.
 * See docs/modal.md. */
#ifndef EMA_WAVENUMBER_H
#define EMA_WAVENUMBER_H

#include <complex.h>
#include <stddef.h>
#include "ema/status.h"
#include "ema/frfset.h"
#include "ema/modal.h"

/* One spatial harmonic of a ring. */
typedef struct ema_wavenumber_channel {
    int n;                  /* circumferential wavenumber, 0 .. N/2 (N points on the ring) */
    int sine;               /* 0: pattern cos(n theta - phase_rad); 1: sin(n theta - phase_rad)
                               (never for n = 0 or N/2) */
    double phase_rad;       /* n theta_ref, for n = N/2 (N even) n theta_0: see
                               ema_wavenumber_split */
    double energy_ratio;    /* sum of |H|^2 over the channel's FRFs and lines, divided by that of
                               the strongest channel, in [0, 1] */
    ema_frf_set *frf;       /* the channel's FRFs, one per fixed DOF (owned): the responses are
                               the fixed DOFs, the reference is the ring's first node */
} ema_wavenumber_channel;

/* A set split into harmonics. The transform pair, for the ring points k = 0..N-1 at angles
 * theta_k and one fixed DOF:
 *   C_c(w) = w_c sum_k H_k(w) g_c(theta_k),   H_k(w) = sum_c C_c(w) g_c(theta_k),
 * g_c = cos(n (theta - theta_ref)) or sin(n (theta - theta_ref)), w_c = 1/N for n = 0 and
 * n = N/2, else 2/N: exact for angles theta_0 + 2 pi k / N in any order. theta_ref, the
 * orientation of the harmonics, is the angle of the first fixed DOF that has one (else theta_0),
 * so that the member of a doublet that the fixed DOFs see lies in one cos channel instead of being
 * shared with a sin channel; the channel n = N/2 of an even ring can only be
 * cos(N/2 (theta - theta_0)). Plain data; release with ema_wavenumber_split_free. */
typedef struct ema_wavenumber_split {
    size_t n_ring;          /* N points on the ring, >= 4 */
    int ring_is_ref;        /* 1: the ring is the references' side (roving hammer); 0: the
                               responses' side */
    int *ring_node;         /* n_ring ring nodes, in the order of the set's points table */
    double *ring_angle_rad; /* n_ring angles, rad */
    double ref_angle_rad;   /* theta_ref, rad */
    size_t n_fixed;         /* DOFs on the other side of the grid */
    size_t *frf_index;      /* n_fixed x n_ring: the set's FRF of fixed DOF f and ring point k
                               at frf_index[f + k * n_fixed] */
    size_t n_channels;      /* N harmonics in all (cos for n = 0 .. N/2, sin for 0 < n < N/2) */
    ema_wavenumber_channel *channels;
} ema_wavenumber_split;

/* Split a set into circumferential harmonics. The set must be a complete responses x
 * references grid (each pair once) and carry a points table (ema_frf_set_set_points) in which
 * every node of one side (the references if both qualify and they are more) has an angle, all
 * angles being theta_0 + 2 pi k / N for distinct k = 0..N-1 (within 0.01 degrees), N >= 4.
 * set: not modified. out: receives the split. Returns EMA_OK, EMA_EINVAL (no such ring: the
 * detail names the node and the angle expected), EMA_ENOMEM. */
EMA_API ema_status ema_wavenumber_split_create(const ema_frf_set *set, ema_wavenumber_split **out,
                                               ema_error *err);

/* Release a split; NULL is a no-op. */
EMA_API void ema_wavenumber_split_free(ema_wavenumber_split *s);

/* Pattern g_c(theta) of channel c: cos(n theta - phase) or sin(n theta - phase). theta in rad. */
EMA_API double ema_wavenumber_pattern(const ema_wavenumber_channel *c, double theta_rad);

/* Settings of identification per harmonic. Start from ema_wavenumber_config_default(). */
typedef struct ema_wavenumber_config {
    int plscf;              /* 0: LSCE poles, 1: pLSCF poles (default 1) */
    double min_energy_ratio; /* channels with energy_ratio below this are not identified
                               (default 1e-3: 30 dB below the strongest) */
    int residuals;          /* fit lower and upper residuals in LSFD (default 1) */
    double leak_ratio;      /* a mode whose amplitude over the ring is below leak_ratio times
                               that of a mode of another harmonic at nearly the same pole
                               (frequency within 0.5 %, damping within 20 %) is taken for
                               leakage of that mode and dropped: a test not exactly
                               axisymmetric leaks every mode into the other harmonics, which
                               the estimator identifies at high signal-to-noise ratios
                               (default 0.1, 20 dB; 0 keeps every mode) */
    int uncertainty;        /* 1 (default): frequency and damping uncertainty and the
                               contaminated flag of each mode (ema_pole_uncertainty on its
                               harmonic, and the aliasing of the ring: docs/modal.md); 0: not
                               written (two poles of one harmonic that are one mode found twice
                               are merged either way) */
} ema_wavenumber_config;

/* Defaults of the fields above. */
EMA_API ema_wavenumber_config ema_wavenumber_config_default(void);

/* Identify modes per harmonic: in every channel strong enough, poles over model orders
 * (ema_lsce_poles or ema_plscf_poles with cfg), stabilization and automatic selection (sel);
 * residues by LSFD on the channel's FRFs with the channel's own poles. A mode found in channel c
 * with residues rho_f at the fixed DOFs has the residues rho_f g_c(theta_k) at the FRF of fixed
 * DOF f and ring point k, which gives the mode set over the original DOFs (ema_modal_modes:
 * shapes, scaling, MPC, MPD); its wavenumber n is the channel's. Channels where no cluster of
 * stable poles is found give no mode.
 * set: FRFs and points (not modified). cfg, sel, wcfg: settings, NULL for the defaults (cfg's
 * order_max is used as given for every channel). modes: receives the modes, sorted by frequency.
 * diagram: if not NULL, receives the poles of every identified channel in one diagram (vectors
 * left out). fit: if not NULL, receives the assembled LSFD result over the set's FRFs.
 * Returns EMA_OK, EMA_EINVAL (no ring, settings), EMA_ENODATA (no mode in any channel),
 * EMA_ENOMEM, or an error of the estimator (the detail names the channel). */
EMA_API ema_status ema_wavenumber_modes(const ema_frf_set *set, const ema_modal_config *cfg,
                                        const ema_select_config *sel,
                                        const ema_wavenumber_config *wcfg, ema_mode_set **modes,
                                        ema_stab_diagram **diagram, ema_lsfd_result **fit,
                                        ema_error *err);

#endif
