/* Hammer-test campaigns: the `ema-campaign-1` JSON file that describes points, channels,
 * recordings and processing settings. */
#ifndef EMA_CAMPAIGN_H
#define EMA_CAMPAIGN_H

#include <stddef.h>
#include "ema/status.h"
#include "ema/points.h"
#include "ema/frfset.h"

/* Physical quantity recorded by a channel. */
typedef enum ema_quantity {
    EMA_QTY_FORCE = 0,      /* N */
    EMA_QTY_ACCELERATION,   /* m/s^2 */
    EMA_QTY_VELOCITY,       /* m/s */
    EMA_QTY_DISPLACEMENT    /* m */
} ema_quantity;

/* FRF estimators. */
typedef enum ema_estimator {
    EMA_H1 = 0,  /* Gxf / Gff: unbiased by output noise */
    EMA_H2,      /* Gxx / Gfx: unbiased by input noise */
    EMA_HV       /* total least squares between H1 and H2 */
} ema_estimator;

/* One recorded channel. */
typedef struct ema_channel {
    int channel;           /* 1-based channel number in the recording files */
    ema_quantity quantity;
    char unit[16];         /* unit of the physical value, as given ("N", "m/s^2", "g") */
    double unit_factor;    /* factor from `unit` to SI (for "g": 9.80665), 1 for SI units */
    int node;              /* response node (responses only; 0 for the force channel) */
    int direction;         /* EMA_DIR_* code of the response (from the point) */
    double scale;          /* physical value (in `unit`) of a sample value of 1.0 (full scale for
                              integer formats, the stored value for float formats) */
} ema_channel;

/* One recording file: one or several hits at one excitation node. */
typedef struct ema_recording_spec {
    char file[4096];       /* path resolved against the campaign file's folder */
    char file_given[1024]; /* path as written in the campaign */
    int excitation_node;   /* node hit by the hammer */
    int excitation_dir;    /* direction code of the hit (from the point) */
} ema_recording_spec;

/* Processing settings; every field has a documented default (docs/formats.md). A 0 marks the
 * settings chosen from the data (ema_frf_run, docs/frf.md). */
typedef struct ema_processing {
    double band_lo_hz;        /* analysis band, Hz; default 0 */
    double band_hi_hz;        /* default 0 = from the data: up to where the averaged force
                                 spectrum stays within pulse_drop_db of its 0 Hz level, at most
                                 sample rate / 2.56 */
    ema_estimator estimator;  /* default EMA_H1 */
    double trigger_level;     /* fraction of the recording's force peak, (0, 1); default 0.1 */
    double pretrigger_s;      /* time kept before the trigger, s, >= 0; default 0.005 */
    double block_s;           /* block length, s; default 0 = the largest FFT-friendly length
                                 (2^a 3^b 5^c 7^d frames) that fits every hit of the first
                                 recording */
    double force_window_s;    /* force window length after the trigger, s; default 0 = automatic:
                                 ten times the longest pulse of the first recording, >= 2 ms */
    double exp_window_end;    /* value of the exponential window at the block end, (0, 1] (1 =
                                 none); default 0 = from the data: none when the responses of the
                                 first recording decay within the block, else the weakest window
                                 that makes them decay */
    double double_hit_level;  /* a second pulse above this fraction of the hit's peak inside the
                                 block makes a double hit; default 0.05 */
    double decay_limit;       /* a hit is rejected when the RMS of the last 5 % of a windowed
                                 response block exceeds this fraction of its peak; default 0.02 */
    double pulse_drop_db;     /* the band from the data ends where the averaged force spectrum
                                 falls more than this many dB below its 0 Hz level; with a band
                                 given, a hit whose force spectrum falls further inside it is
                                 rejected; default 20 */
} ema_processing;

/* A campaign read from file. Plain data; ema_campaign_free releases it. */
typedef struct ema_campaign {
    char name[256];
    char path[4096];               /* the campaign file as given */
    ema_frf_type frf_type;         /* what the FRFs are written as */
    size_t n_points;
    ema_point *points;
    size_t n_channels;
    ema_channel *channels;         /* in the order of the file */
    size_t force_index;            /* index in channels of the (single) force channel */
    size_t n_recordings;
    ema_recording_spec *recordings;
    ema_processing processing;
} ema_campaign;

/* Processing defaults (see ema_processing). */
EMA_API void ema_processing_default(ema_processing *p);

/* Read and check an `ema-campaign-1` file: keys and types, unique nodes and channels, exactly one
 * force channel, every response node and excitation node among the points, positive scales,
 * processing values in range. Recording files are not opened here (ema_recording_open does).
 * Errors: "<file>: channels[2].node: 7 is not among the points". Returns EMA_OK, EMA_EIO,
 * EMA_EFORMAT, EMA_EINVAL, EMA_ENOMEM. */
EMA_API ema_status ema_campaign_read(const char *path, ema_campaign **out, ema_error *err);

/* Release a campaign; NULL is a no-op. */
EMA_API void ema_campaign_free(ema_campaign *c);

/* Point of a node, or NULL. */
EMA_API const ema_point *ema_campaign_point(const ema_campaign *c, int node);

/* Name of an estimator ("H1", "H2", "Hv") and its parser (0 on success, -1 if unknown). */
EMA_API const char *ema_estimator_name(ema_estimator e);
EMA_API int ema_estimator_parse(const char *name, ema_estimator *e);

#endif
