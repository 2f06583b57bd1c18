/* Plots to SVG or PNG files (PLplot with its cairo driver): stacked x-y panels with an optional
 * right axis, and annotated heatmaps. The file type follows the extension of the path (".svg" or
 * ".png", case-insensitive). Files are written atomically (temporary file, then rename). White
 * background; the caller gives the axis labels, with units ("Frequency (Hz)").
 * Built without PLplot, every function returns EMA_EINVAL ("built without PLplot"). */
#ifndef EMA_PLOT_H
#define EMA_PLOT_H

#include <stddef.h>
#include "ema/status.h"

/* How a series is drawn. */
enum {
    EMA_PLOT_LINE = 0,        /* a polyline; NaN (or, on a log axis, values <= 0) break it */
    EMA_PLOT_MARKERS = 1,     /* a marker at each point; NaN points are skipped */
    EMA_PLOT_LINE_MARKERS = 2 /* both */
};

/* Marker shapes (ema_plot_series.marker). */
enum {
    EMA_PLOT_MARKER_CIRCLE = 0,
    EMA_PLOT_MARKER_SQUARE,
    EMA_PLOT_MARKER_TRIANGLE,
    EMA_PLOT_MARKER_DIAMOND,
    EMA_PLOT_MARKER_PLUS,
    EMA_PLOT_MARKER_CROSS,
    EMA_PLOT_MARKER_DOT,
    EMA_PLOT_MARKER_COUNT
};

/* Number of palette colours: ema_plot_series.color is taken modulo this. Colour 0 is black, then
 * blue, orange, green, red, purple, brown, grey (Tableau-like, distinguishable in print). */
#define EMA_PLOT_N_COLORS 8

/* One data series. Plain data: the arrays are only read, and the caller keeps them. */
typedef struct ema_plot_series {
    const double *x;     /* n abscissae, in the units of the panel's x label */
    const double *y;     /* n ordinates, in the units of the y (or y2) label */
    size_t n;            /* number of points; 0 draws nothing (the legend entry remains) */
    const char *label;   /* legend text, or NULL / "" for no legend entry */
    int style;           /* EMA_PLOT_LINE, EMA_PLOT_MARKERS or EMA_PLOT_LINE_MARKERS */
    int color;           /* palette index, 0..EMA_PLOT_N_COLORS-1 (taken modulo) */
    int marker;          /* EMA_PLOT_MARKER_*, for the marker styles */
    int right_axis;      /* non-zero: plotted against the right axis (y2) of the panel */
    int dashed;          /* non-zero: dashed line */
} ema_plot_series;

/* One panel (a box with axes). A zero-initialised panel is valid: automatic limits, height 1.
 * Axis limits are used when both ends of a pair are finite and min < max; otherwise the range is
 * taken from the data (with a small margin). On a log axis the limits are data values (> 0). */
typedef struct ema_plot_panel {
    const char *title;              /* above the panel, or NULL */
    const char *xlabel, *ylabel;    /* axis labels with units, or NULL */
    const char *y2label;            /* right-axis label; the right axis appears when a series
                                       uses it */
    int xlog, ylog, y2log;          /* non-zero: logarithmic axis (values <= 0 are not drawn) */
    int equal_aspect;               /* non-zero: one unit of x is as long as one unit of y
                                       (the ranges are widened to fit; ring shapes) */
    double xmin, xmax, ymin, ymax;  /* limits (see above); NaN or equal = automatic */
    double y2min, y2max;            /* right-axis limits, same rule */
    const ema_plot_series *series;  /* n_series series, drawn in order */
    size_t n_series;
    double height;                  /* relative height among the stacked panels; <= 0 means 1 */
} ema_plot_panel;

/* Draw n_panels panels stacked top to bottom on one page of width_px x height_px pixels and write
 * it to path (".svg" or ".png"). Panels share nothing; give each its own limits for a common x.
 * width_px, height_px: 200..8000 (a PNG has exactly this size; an SVG this size in points).
 * Returns EMA_OK, EMA_EINVAL (no panel, size out of range, unknown extension, a series without
 * data arrays, no PLplot), EMA_EIO (the file cannot be written: nothing is left behind). */
EMA_API ema_status ema_plot_panels(const char *path, const ema_plot_panel *panels,
                                   size_t n_panels, int width_px, int height_px, ema_error *err);

/* Draw a heatmap of an n_rows x n_cols matrix (column-major: value of row i, column j at
 * values[i + j * n_rows]) with row 0 at the top, a colour bar, and the values written in the
 * cells when annotate is non-zero (two decimals). The colour scale runs from white (0) to dark
 * blue (1) when every value is in [0, 1] (MAC, coherence), otherwise from the smallest to the
 * largest finite value. NaN cells are left grey.
 * row_labels / col_labels: n_rows / n_cols strings shown beside the rows / below the columns, or
 * NULL for 1-based numbers. xlabel, ylabel, title: or NULL.
 * width_px, height_px: 200..8000, or 0 for a size that follows the matrix.
 * Returns as ema_plot_panels (EMA_EINVAL also for an empty matrix). */
EMA_API ema_status ema_plot_heatmap(const char *path, const char *title, const double *values,
                                    size_t n_rows, size_t n_cols,
                                    const char *const *row_labels,
                                    const char *const *col_labels, const char *xlabel,
                                    const char *ylabel, int annotate, int width_px,
                                    int height_px, ema_error *err);

/* Limits lo < hi of a logarithmic axis that show the positive values y[i] with x[i] in
 * [xlo, xhi] (NaN bounds: every x) in the lower fill fraction of the axis, 0 < fill <= 1 (a
 * curve drawn over markers, kept below a legend at the top), reaching down at most max_decades
 * decades below the largest value. Without a positive value: lo = hi = NaN (automatic limits).
 * Works without PLplot. */
EMA_API void ema_plot_log_limits(const double *x, const double *y, size_t n, double xlo,
                                 double xhi, double fill, double max_decades, double *lo,
                                 double *hi);

/* Non-zero when the library was built with PLplot (plots can be drawn). */
EMA_API int ema_plot_available(void);

#endif
