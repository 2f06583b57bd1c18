/* Virtual hammer tests: exact time responses of a modal model to hammer pulses, recorded the way a
 * data acquisition system would (anti-aliasing filter, sensor noise, 24-bit full scale), and
 * written as an `ema-campaign-1` campaign (JSON + FLAC recordings) that `ema frf` reads.
 * See docs/simulate.md ("Virtual hammer test").
 *
 * The model is a set of real, mass-normalised modes with viscous modal damping: the receptance
 * between DOFs j and i is sum_r phi_jr phi_ir / (w_r^2 - w^2 + 2 i zeta_r w_r w). Responses are
 * computed in the time domain without any circular convolution: each mode's response to each
 * pulse is the exact convolution of the pulse with the mode's impulse response
 * h_r(t) = exp(-zeta_r w_r t) sin(w_dr t) / w_dr, evaluated in closed form sample by sample. */
#ifndef EMA_SIMULATE_H
#define EMA_SIMULATE_H

#include <stddef.h>
#include <stdint.h>
#include "ema/status.h"
#include "ema/points.h"
#include "ema/modes.h"

/* Shape of a hammer force pulse of contact time T, starting at t0 (zero outside [t0, t0 + T]). */
typedef enum ema_simulate_pulse_shape {
    EMA_SIMULATE_HALF_SINE = 0, /* F sin(pi (t - t0) / T); first spectral zero at 1.5 / T */
    EMA_SIMULATE_HANN           /* F sin^2(pi (t - t0) / T), smooth at both ends; zero at 2 / T */
} ema_simulate_pulse_shape;

/* One hammer pulse. Plain data. */
typedef struct ema_simulate_pulse {
    ema_simulate_pulse_shape shape;
    double start_s;     /* contact start t0, s, >= 0 */
    double duration_s;  /* contact time T, s, > 0 */
    double peak_n;      /* peak force F, N (any sign) */
} ema_simulate_pulse;

/* A modal model for simulation: n_modes real modes over n_dof DOFs. Owns every array; allocate
 * with ema_simulate_model_alloc(), release with ema_simulate_model_free(). */
typedef struct ema_simulate_model {
    size_t n_modes;
    size_t n_dof;
    double *frequency_hz;  /* n_modes undamped natural frequencies, Hz, > 0 */
    double *damping_ratio; /* n_modes viscous damping ratios, in [0, 1) */
    double *shape;         /* n_dof x n_modes column-major, mass-normalised, 1/sqrt(kg): mode r at
                              DOF j is shape[j + r * n_dof]. A row of zeros is a fixed point. */
    int *dof_node;         /* n_dof node numbers (unique, >= 1) */
} ema_simulate_model;

/* Allocate a model of n_modes modes over n_dof DOFs, everything zeroed (dof_node too).
 * Returns EMA_OK, EMA_EINVAL (n_dof or n_modes is 0), EMA_ENOMEM. */
EMA_API ema_status ema_simulate_model_alloc(ema_simulate_model **out, size_t n_modes,
                                            size_t n_dof, ema_error *err);

/* Release a model; NULL is a no-op. */
EMA_API void ema_simulate_model_free(ema_simulate_model *m);

/* Build a model from a mode set with mass-normalised real shapes (scaling "mass-normalised";
 * imaginary parts must be below 1e-9 of the largest coefficient).
 * n: DOFs of the new model; node[j]: node number DOF j gets in the model; set_node[j]: node of the
 * set whose shape coefficients DOF j takes, or 0 for a fixed point (zero shape, for example a
 * fixed rim). All of the set's modes are kept. Returns EMA_OK, EMA_EINVAL (scaling, complex
 * shape, set_node not in the set, bad frequency or damping), EMA_ENOMEM. */
EMA_API ema_status ema_simulate_model_from_modes(const ema_mode_set *set, size_t n,
                                                 const int *node, const int *set_node,
                                                 ema_simulate_model **out, ema_error *err);

/* Force of a pulse train at t_k = t0_s + k / fs_hz, k = 0..n-1, N, into out (n values; the
 * caller owns it). Overlapping pulses add. */
EMA_API void ema_simulate_force(const ema_simulate_pulse *pulses, size_t n_pulses, double t0_s,
                                double fs_hz, size_t n, double *out);

/* Exact accelerations, m/s^2, at DOFs resp_dof[0..n_resp-1] of model m, at t_k = k / fs_hz,
 * k = 0..n-1, for the pulse train applied at DOF exc_dof (all at rest at t = 0).
 * These are samples of the continuous signals: no anti-aliasing filter (see ema_simulate_run).
 * out: n x n_resp column-major (response c at out[k + c * n]), caller-owned.
 * Returns EMA_OK, EMA_EINVAL (DOF out of range, fs_hz <= 0, pulse with start < 0 or T <= 0),
 * EMA_ENOMEM. */
EMA_API ema_status ema_simulate_accel(const ema_simulate_model *m, size_t exc_dof,
                                      const size_t *resp_dof, size_t n_resp,
                                      const ema_simulate_pulse *pulses, size_t n_pulses,
                                      double fs_hz, size_t n, double *out, ema_error *err);

/* Settings of a virtual hammer test. Start from ema_simulate_config_default(). */
typedef struct ema_simulate_config {
    /* acquisition */
    double fs_hz;              /* output sample rate, Hz, integer-valued, >= 64 (2560) */
    int oversample;            /* simulation rate / fs_hz, 0 = automatic (>= 4 and above the
                                  highest modal frequency + fs_hz), else 2..64 */
    size_t hits;               /* hits per recording, 1..64 (3) */
    double hit_period_s;       /* time reserved for each hit, s (1.25) */
    double first_hit_s;        /* nominal contact start within its period, s (0.1) */
    double delay_jitter_s;     /* random extra delay, uniform in [0, delay_jitter_s), s (0.02) */
    /* hammer */
    ema_simulate_pulse_shape shape;   /* (half-sine) */
    double pulse_duration_s;   /* nominal contact time, s (2e-3) */
    double duration_jitter;    /* relative spread, T uniform in T0 (1 +- duration_jitter) (0.1) */
    double peak_force_n;       /* nominal peak force, N, > 0 (800) */
    double amplitude_jitter;   /* relative spread of the peak force, in [0, 1) (0.2) */
    /* sensors */
    double snr_db;             /* noise: each channel's RMS over the response windows (noise_window_s
                                  after each contact start) over the noise RMS, dB; INFINITY = no
                                  noise (50). A channel without response (fixed point) gets the
                                  smallest noise level of the other acceleration channels. */
    double noise_window_s;     /* s, > 0 (1.0) */
    double headroom;           /* full scale >= headroom x channel peak (rounded up to 1, 2, 2.5
                                  or 5 x 10^k), >= 1 (2) */
    /* faults, recording numbers are 1-based, 0 = none */
    size_t double_hit_in;      /* in this recording the second hit (the only one if hits = 1)
                                  has a rebound pulse 5-20 ms after the first, 30-60 % of it */
    size_t overload_in;        /* in this recording the second hit is so hard that its peak on the
                                  most loaded channel is overload_factor x full scale */
    double overload_factor;    /* > 1 (1.5) */
    uint64_t seed;             /* random stream; same seed, same campaign (1) */
    /* written to the campaign's "processing" block for `ema frf` */
    double band_hz[2];         /* (20, 320) */
    double trigger_level;      /* fraction of the force peak (0.1) */
    double pretrigger_s;       /* (0.01) */
    double block_s;            /* (1.0) */
    double force_window_s;     /* (0.01) */
    double exp_window_end;     /* exponential window value at the end of the block (0.2) */
} ema_simulate_config;

/* Fill cfg with the defaults given in parentheses above. */
EMA_API void ema_simulate_config_default(ema_simulate_config *cfg);

/* The measurement layout: points, response channels and roving excitation points. Plain data,
 * the arrays stay owned by the caller. Every node named must be a DOF of the model. */
typedef struct ema_simulate_layout {
    size_t n_points;
    const ema_point *points;   /* geometry written to the campaign; labels name the recordings
                                  (hits/<label>.flac) and must be letters, digits, '-' or '_' */
    size_t n_resp;
    const int *resp_node;      /* acceleration channels 2..n_resp+1 (channel 1 is the force) */
    size_t n_rec;
    const int *exc_node;       /* one recording per excitation node */
} ema_simulate_layout;

/* A simulated campaign held in memory. Allocated by ema_simulate_run(), released with
 * ema_simulate_campaign_free(). */
typedef struct ema_simulate_campaign {
    char name[128];            /* campaign name ("" until set by the caller) */
    ema_simulate_config cfg;   /* settings used (copy) */
    double fs_hz;              /* sample rate, Hz */
    int oversample;            /* simulation rate / fs_hz used */
    size_t n_samples;          /* samples per recording */
    size_t n_chan;             /* channels: force, then the responses */
    size_t n_rec;              /* recordings */
    double *data;              /* physical values (N, m/s^2) before quantisation and clipping:
                                  sample k of channel c of recording r at
                                  data[k + n_samples * (c + n_chan * r)] */
    double *scale;             /* n_chan full-scale values (physical value at digital 1.0) */
    double *noise_rms;         /* n_chan x n_rec noise standard deviations, [c + n_chan r] */
    int *resp_node;            /* n_chan - 1 response nodes */
    int *exc_node;             /* n_rec excitation nodes */
    size_t n_points;
    ema_point *points;         /* n_points */
    size_t *pulse_first;       /* n_rec + 1: pulses of recording r are pulses[pulse_first[r] ..
                                  pulse_first[r+1]-1], in time order */
    ema_simulate_pulse *pulses;
} ema_simulate_campaign;

/* Simulate every recording of a layout with model m. Deterministic for a given cfg->seed.
 * Returns EMA_OK, EMA_EINVAL (cfg out of range, node not in the model, duplicate label: detail
 * names the field), EMA_ENOMEM. */
EMA_API ema_status ema_simulate_run(const ema_simulate_model *m, const ema_simulate_layout *layout,
                                    const ema_simulate_config *cfg, ema_simulate_campaign **out,
                                    ema_error *err);

/* Release a campaign; NULL is a no-op. */
EMA_API void ema_simulate_campaign_free(ema_simulate_campaign *c);

/* Quantised 24-bit code of a physical value: round(x / scale * 2^23), clipped to
 * [-2^23, 2^23 - 1]. scale > 0. */
EMA_API int32_t ema_simulate_quantise(double x, double scale);

/* Write the campaign to directory dir (created if missing): dir/campaign.json (ema-campaign-1),
 * dir/hits/<label>.flac (24-bit FLAC, one channel per campaign channel, sample = physical / scale)
 * and, if truth is not NULL, dir/truth.json (ema-modes-1). Everything is written into
 * dir/.tmp-simulate.<pid>/ first and moved into place at the end, campaign.json last; on failure
 * or cancellation nothing new is left in dir. cancel (may be NULL) is polled between files; when it
 * returns non-zero the write stops with EMA_EIO ("interrupted").
 * Returns EMA_OK, EMA_EINVAL (label not usable as a file name), EMA_EIO. */
EMA_API ema_status ema_simulate_write(const ema_simulate_campaign *c, const char *dir,
                                      const ema_mode_set *truth, int (*cancel)(void *user),
                                      void *user, ema_error *err);

#endif
