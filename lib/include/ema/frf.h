/* FRF estimation from hammer hits: windows, spectra, H1/H2/Hv, coherence, linear averaging, and
 * the whole campaign run (recordings processed in parallel, streamed one at a time). */
#ifndef EMA_FRF_H
#define EMA_FRF_H

#include <complex.h>
#include <stddef.h>
#include "ema/status.h"
#include "ema/campaign.h"
#include "ema/frfset.h"
#include "ema/hits.h"

/* Settings of a spectral estimator for one excitation point. */
typedef struct ema_frf_config {
    double fs_hz;            /* sample rate, Hz, > 0 */
    size_t block_len;        /* frames per block (the FFT length), >= 16 */
    size_t n_resp;           /* response channels, >= 1 */
    double band_lo_hz;       /* lines from band_lo_hz ... */
    double band_hi_hz;       /* ... to band_hi_hz (<= fs/2) are kept */
    size_t force_flat;       /* force window: 1 over the first force_flat frames of the block, */
    size_t force_taper;      /* then a half-cosine taper over force_taper frames, then 0 */
    double exp_tau_s;        /* exponential window time constant, s; 0 = none */
    const int *diff_order;   /* n_resp entries: power of (i omega) that turns each response into
                                the FRF's quantity (acceleration -> accelerance 0, -> mobility -1,
                                -> receptance -2; velocity -> accelerance +1 ...); NULL = all 0 */
    double decay_limit;      /* see ema_processing; 0 disables the check. A response whose tail
                                is within 3 times the RMS of its first noise_frames frames (the
                                noise before the hit) counts as decayed. */
    size_t noise_frames;     /* frames at the block start that hold only noise; 0 = none */
    double pulse_drop_db;    /* see ema_processing; 0 disables the check */
    double check_lo_hz;      /* the pulse check looks at lines from check_lo_hz to check_hi_hz; */
    double check_hi_hz;      /* both 0 = every kept line */
} ema_frf_config;

/* Fill a config with no windows, no checks, all lines, diff_order NULL. */
EMA_API void ema_frf_config_default(ema_frf_config *cfg, double fs_hz, size_t block_len,
                                    size_t n_resp);

/* Spectral estimator: holds the FFT plan, window buffers and the running sums
 * Gff, Gxf, Gxx over accepted hits (linear averaging). Opaque. */
typedef struct ema_frf_estimator ema_frf_estimator;

/* Create an estimator. cfg is copied (diff_order too). Returns EMA_OK, EMA_EINVAL, EMA_ENOMEM. */
EMA_API ema_status ema_frf_estimator_create(ema_frf_estimator **out, const ema_frf_config *cfg,
                                            ema_error *err);

/* Destroy an estimator; NULL is a no-op. */
EMA_API void ema_frf_estimator_destroy(ema_frf_estimator *est);

/* Forget the sums (keep plan and settings). */
EMA_API void ema_frf_estimator_reset(ema_frf_estimator *est);

/* Window one hit's block, check it (pulse spectrum inside the band, decay of every response),
 * and add it to the sums if it passes. force: block_len force samples, N; resp: n_resp arrays of
 * block_len response samples in SI units. hit (may be NULL) receives the verdict; a hit already
 * rejected is not added. Returns EMA_OK (accepted or rejected: see hit), EMA_EINVAL. */
EMA_API ema_status ema_frf_estimator_push(ema_frf_estimator *est, const double *force,
                                          const double *const *resp, ema_hit *hit,
                                          ema_error *err);

/* Add the sums of src to dst (same configuration). Returns EMA_OK or EMA_EDIM. */
EMA_API ema_status ema_frf_estimator_merge(ema_frf_estimator *dst, const ema_frf_estimator *src,
                                           ema_error *err);

/* Number of hits in the sums. */
EMA_API size_t ema_frf_estimator_count(const ema_frf_estimator *est);

/* Kept lines: the first is k0 (frequency k0 * fs / block_len), *n_lines of them. */
EMA_API void ema_frf_estimator_lines(const ema_frf_estimator *est, size_t *k0, size_t *n_lines);

/* FRFs and coherence from the sums. h: n_lines x n_resp column-major (response j, line k at
 * h[k + j * ld]); coherence likewise (may be NULL); ld >= n_lines.
 * Returns EMA_OK or EMA_ENODATA (no hit in the sums). */
EMA_API ema_status ema_frf_estimator_result(const ema_frf_estimator *est, ema_estimator which,
                                            double complex *h, double *coherence, size_t ld,
                                            ema_error *err);

/* What happened to one recording of a campaign run. */
typedef struct ema_frf_recording_report {
    size_t n_found;            /* hits found */
    size_t n_accepted;         /* hits accepted */
    double min_coherence;      /* smallest coherence in the band of the averaged FRFs of this
                                  recording's excitation node (NaN with fewer than two hits) */
    double min_coherence_resp[16]; /* the same per response channel (the first 16) */
    size_t n_hits;             /* entries in hits (at most 64 are kept) */
    ema_hit hits[64];
    int read;                  /* 1 when the recording was read and its hits examined (0 when the
                                  run stopped on another recording's error first) */
} ema_frf_recording_report;

/* Summary of a campaign run: the settings used (each either given by the campaign or chosen from
 * the data, which the *_from_data flags tell) and what happened per recording. Plain data;
 * ema_frf_report_free releases it. */
typedef struct ema_frf_report {
    double fs_hz;              /* sample rate of the recordings, Hz */
    double block_s;            /* block length used, s */
    double df_hz;              /* line spacing, Hz */
    double force_window_s;     /* force window length used, s */
    double exp_tau_s;          /* exponential window time constant, s (0 = none) */
    size_t n_samples;          /* samples decoded (frames x channels), all recordings */
    size_t n_recordings;
    ema_frf_recording_report *recordings;
    /* the analysis band: the lines of the FRFs written (every line to fs/2 with full_band) */
    double band_lo_hz;
    double band_hi_hz;
    int band_from_data;        /* 1: no band_hz given; band_hi_hz is the last line where the
                                  averaged force spectrum is within pulse_drop_db of its 0 Hz
                                  level, at most band_limit_hz */
    double band_limit_hz;      /* the ceiling of a band from the data: fs / 2.56 */
    double band_drop_hz;       /* first line where the averaged force spectrum is more than
                                  pulse_drop_db below its 0 Hz level; NaN when it stays within up
                                  to band_limit_hz */
    double band_edge_db;       /* the averaged force spectrum at band_hi_hz against its 0 Hz
                                  level, dB (<= 0) */
    double pulse_drop_db;      /* the limit used */
    size_t block_len;          /* frames per block (the FFT length) */
    int block_from_data;       /* 1: no block_s given: the largest length of the form
                                  2^a 3^b 5^c 7^d that fits every hit of the first recording */
    size_t block_room;         /* frames that fit every hit of the first recording */
    int exp_window_from_data;  /* 1: no exp_window_end given: none when every response of the
                                  first recording decays in the block, else the weakest window
                                  that brings its tails to half of decay_limit (down to 0.01) */
    double exp_window_end;     /* value of the exponential window at the block end (1 = none) */
    double tail_worst;         /* without exponential window, the largest tail RMS / peak of a
                                  response of the first recording's hits (the decay check) */
    int tail_worst_resp;       /* its response channel (1-based among the responses), 0 if none */
} ema_frf_report;

EMA_API void ema_frf_report_free(ema_frf_report *r);

/* Options of a campaign run. */
typedef struct ema_frf_run_options {
    int estimator;             /* -1: the campaign's; else an ema_estimator */
    int n_threads;             /* 0: one per core */
    int full_band;             /* keep every line from 0 to fs/2 instead of the band */
    void (*progress)(void *ctx, size_t done, size_t total);  /* may be NULL; called from the
                                                               calling thread or workers */
    void *progress_ctx;
} ema_frf_run_options;

EMA_API void ema_frf_run_options_default(ema_frf_run_options *o);

/* Run a campaign: read every recording (checked against the campaign: channel count, one sample
 * rate), find and check the hits, window, estimate and average per excitation node. Settings the
 * campaign leaves out are chosen from the data (docs/frf.md): the block length from the first
 * recording, the exponential window from the decay of its responses, and the band from the
 * force spectrum averaged over every accepted hit. The set has one FRF per (excitation node,
 * response channel), in the order of first appearance of the excitation node, with coherence, the
 * exponential window's time constant and the campaign's points. A recording with no accepted hit
 * is an error (EMA_ENODATA, detail names the first such file and the reasons; every recording is
 * still examined, so the report is complete). Returns EMA_OK, EMA_EIO, EMA_EFORMAT, EMA_ENODATA,
 * EMA_EINVAL, EMA_ENOMEM. report (may be NULL) receives the report, also on EMA_ENODATA. */
EMA_API ema_status ema_frf_run(const ema_campaign *c, const ema_frf_run_options *opt,
                               ema_frf_set **out, ema_frf_report **report, ema_error *err);

#endif
