/* The campaign report: the whole chain (FRFs, modes, synthesis, MAC, tire model fit) run on a
 * campaign with every stage's result kept as a file in one folder, and a self-contained HTML page
 * (plots inlined as SVG, also written as PNG) built from those files alone. See docs/report.md. */
#ifndef EMA_REPORT_H
#define EMA_REPORT_H

#include <stddef.h>
#include "ema/status.h"

/* Settings of a report run. Start from ema_report_config_default(). The strings are only read. */
typedef struct ema_report_config {
    const char *campaign_path; /* ema-campaign-1 file, required */
    const char *out_dir;       /* folder of the stage files and index.html (must exist), required */
    const char *params_path;   /* ema-tire-1 start parameters of the tire fit and the model, or
                                  NULL for the GL073A defaults */
    const char *method;        /* pole estimator: "lsce", "plscf", or NULL (default): as ema
                                  modes, pLSCF per wavenumber and LSCE on the whole set */
    int wavenumber;            /* 1: identify per circumferential wavenumber
                                  (ema_wavenumber_modes, with method's estimator), an error when
                                  the campaign's points form no ring; 0 (default): per wavenumber
                                  when they do (ema_identify), else the whole set */
    double band_hz[2];         /* modal band, Hz; {0, 0} = the whole FRF axis */
    int order_max;             /* highest model order, 2..2000, or 0 (default) for automatic:
                                  as ema modes (60; for pLSCF on the whole set about 120 poles
                                  at the highest order); lowered step by step (with a note) when
                                  the band has too few lines for it */
    int n_threads;             /* FRF workers, 0 = one per core */
    int whole_set;             /* 1: identify on the whole set even when the points form a ring
                                  (ema modes --no-wavenumber); 0 (default) */
    void (*progress)(void *ctx, const char *stage, double fraction); /* may be NULL; stage name
                                  and the fraction of the whole run done, 0..1 */
    void *progress_ctx;
} ema_report_config;

/* Defaults of the fields above (paths NULL). */
EMA_API void ema_report_config_default(ema_report_config *cfg);

#define EMA_REPORT_MAX_STAGES 16

/* What happened to one stage of the chain. Plain data. */
typedef struct ema_report_stage {
    char name[32];    /* "frf", "modes", "synth", "mac", "tire-fit", "model-mac", "diagnose", ... */
    int done;         /* 1: its files are in the folder; 0: skipped (see note) */
    char note[512];   /* why it was skipped, or a remark on what was used; "" if none */
    char files[256];  /* the stage files it wrote, space-separated */
    double seconds;   /* wall time, s */
} ema_report_stage;

/* The stages of a run, in order. Plain data. */
typedef struct ema_report_log {
    size_t n_stages;
    ema_report_stage stages[EMA_REPORT_MAX_STAGES];
} ema_report_log;

/* Append a stage record to log (ignored when the log is full). note, files: or NULL. */
EMA_API void ema_report_log_add(ema_report_log *log, const char *name, int done,
                                const char *note, const char *files, double seconds);

/* Run the chain on the campaign and write each stage's files into cfg->out_dir:
 * frf (FRF.uff, frf-report.json), modes (modes.json with family and n from the tire shape
 * classification, stabilization.csv), synth (synth.uff, synth-errors.csv), mac (mac.csv,
 * AutoMAC), tire-fit (tire-params.json, tire-fit.csv, tire-fit-params.csv, tire-model.csv) and
 * model-mac (model-modes.json, mac-model.csv, mac-model-pairs.csv). FRFs and modes are required;
 * a later stage that cannot run (too few classified modes, ...) is recorded in log as skipped
 * with the reason, which is not an error. log: receives the records (cleared first).
 * Returns EMA_OK, EMA_EINVAL (config), EMA_EIO, EMA_EFORMAT, EMA_ENODATA, EMA_ENOMEM and the
 * errors of the FRF and modal stages (detail names the file). */
EMA_API ema_status ema_report_run(const ema_report_config *cfg, ema_report_log *log,
                                  ema_error *err);

/* Write dir/index.html (and the plots as dir/<name>.svg and dir/<name>.png) from the stage files
 * found in dir and the campaign file: nothing is computed, the numbers shown are those of the
 * files. Missing optional stage files give a visible note. log: the stage records shown in the
 * run log (may be NULL). index.html is written last and atomically.
 * Returns EMA_OK, EMA_EIO, EMA_EFORMAT (a stage file cannot be read: detail names it),
 * EMA_ENOMEM, EMA_EINVAL (built without PLplot). */
EMA_API ema_status ema_report_write(const char *dir, const char *campaign_path,
                                    const ema_report_log *log, ema_error *err);

#endif
