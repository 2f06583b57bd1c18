/* Output files that appear whole or not at all. */
#ifndef EMA_IO_H
#define EMA_IO_H

#include <stdio.h>
#include "ema/status.h"

/* An output being written: data go to `<path>.tmp.<pid>` in the target folder and reach `path` only
 * by ema_outfile_commit() (flush, fsync, rename). "-" writes to stdout directly. Plain data. */
typedef struct ema_outfile {
    FILE *fp;             /* stream to write to; valid between open and commit/abort */
    char path[4096];      /* final path */
    char tmp_path[4200];  /* temporary path ("" for stdout) */
    int is_stdout;
} ema_outfile;

/* Temporary name used for an output path: "<path>.tmp.<pid>" (the tools remove it on SIGINT). */
EMA_API void ema_outfile_tmp_name(char *buf, size_t cap, const char *path, long pid);

/* Open path for writing through a temporary file. Returns EMA_OK or EMA_EIO (detail names path). */
EMA_API ema_status ema_outfile_open(ema_outfile *of, const char *path, ema_error *err);

/* Finish: flush, fsync, close and rename onto the final path. On failure the temporary file is
 * removed and the final path is untouched. Returns EMA_OK or EMA_EIO. */
EMA_API ema_status ema_outfile_commit(ema_outfile *of, ema_error *err);

/* Abandon: close and remove the temporary file; the final path is untouched. Safe to call twice. */
EMA_API void ema_outfile_abort(ema_outfile *of);

#endif
