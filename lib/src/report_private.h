/* Private declarations shared by the report's files: the stage runner (report.c), the plots
 * drawn from the stage files (report_plot.c) and the HTML page (report_page.c). Not installed. */
#ifndef EMA_REPORT_PRIVATE_H
#define EMA_REPORT_PRIVATE_H

#include <stdio.h>
#include <jansson.h>
#include "ema/frfset.h"
#include "ema/modes.h"
#include "ema/status.h"

#define PATH_CAP 4600

/* dir + "/" + name into buf. */
static inline void ema_rp_join(char *buf, size_t cap, const char *dir, const char *name)
{
    snprintf(buf, cap, "%s/%s", dir, name);
}

/* A CSV file as strings: a header and rows of cells (no quoting: the stage files have none). */
typedef struct csv {
    size_t n_rows, n_cols;
    char **head;   /* n_cols */
    char ***rows;  /* n_rows x n_cols (missing cells are "") */
    char *buf;
} csv;

/* Read a whole file into a new NUL-terminated buffer (free()); len may be NULL. */
ema_status ema_rp_read_text(const char *path, char **out, size_t *len, ema_error *err);
/* Read a CSV stage file; release with ema_rp_csv_free (NULL is a no-op). */
ema_status ema_rp_csv_read(const char *path, csv **out, ema_error *err);
void ema_rp_csv_free(csv *c);
/* Column of a header name, or -1. */
int ema_rp_csv_col(const csv *c, const char *name);
/* Number in a cell, NaN if it is not one. */
double ema_rp_cell_num(const char *s);
/* Non-zero when dir/name is a regular file. */
int ema_rp_file_exists(const char *dir, const char *name);

/* Plots of the page: each draws one figure to path (.svg or .png) from its context. */
typedef struct frf_plot {
    const ema_frf_set *meas, *syn;
    size_t i;           /* FRF index (same in both sets) */
    const char *unit;   /* "(m/s^2)/N" */
    char title[160];
} frf_plot;
ema_status ema_rp_draw_frf(const char *path, void *ctx, ema_error *err);

typedef struct stab_plot {
    const csv *poles;
    const ema_frf_set *set;
    const ema_mode_set *ms;
} stab_plot;
ema_status ema_rp_draw_stab(const char *path, void *ctx, ema_error *err);

/* The mode shape of a ring: tread and sidewall radial DOFs at their angles. */
typedef struct ring_plot {
    const ema_mode_set *ms;
    size_t k;
    double radius_m;
    char title[160];
} ring_plot;
ema_status ema_rp_draw_ring(const char *path, void *ctx, ema_error *err);

typedef struct heat_plot {
    const csv *t;
    const char *title, *xlabel, *ylabel;
    size_t n_cols;       /* columns shown: col[0..n_cols) (0-based among the value columns), */
    const size_t *col;   /* or all of them when col is NULL */
} heat_plot;
ema_status ema_rp_draw_heat(const char *path, void *ctx, ema_error *err);

typedef struct tire_plot {
    const csv *fit, *model;
} tire_plot;
ema_status ema_rp_draw_tire(const char *path, void *ctx, ema_error *err);

typedef struct diag_plot {
    json_t *modes;
} diag_plot;
ema_status ema_rp_draw_diag(const char *path, void *ctx, ema_error *err);

#endif
