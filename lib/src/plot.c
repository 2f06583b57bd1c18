/* Plots with PLplot's cairo driver: stacked x-y panels and annotated heatmaps, written through a
 * temporary file and a rename. PLplot keeps its streams in global tables: each plot makes its own
 * stream, ends it, and returns to the caller's stream, under a lock that serialises plotting. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "ema/io.h"
#include "ema/plot.h"
#include "internal.h"

#ifdef EMA_HAVE_PLPLOT

#include <pthread.h>
#include <sys/stat.h>
#include <plplot.h>

static pthread_mutex_t plot_mutex = PTHREAD_MUTEX_INITIALIZER;

/* Palette: cmap0 index 0 is the background, 1 the axes, 2.. the series colours, then greys. */
static const unsigned char palette[EMA_PLOT_N_COLORS][3] = {
    {0, 0, 0},       {31, 119, 180}, {255, 127, 14}, {44, 160, 44},
    {214, 39, 40},   {148, 103, 189}, {140, 86, 75}, {127, 127, 127},
};
enum { COL_BG = 0, COL_AXES = 1, COL_SERIES = 2, COL_GRID = 2 + EMA_PLOT_N_COLORS, COL_NAN, COL_WHITE,
       N_COL0 };

/* Hershey glyphs of the markers (drawn with plsym, shown in legends with "#(code)"). */
static const int marker_glyph[EMA_PLOT_MARKER_COUNT] = {840, 851, 852, 843, 845, 846, 850};

static int series_color(int c)
{
    int k = c % EMA_PLOT_N_COLORS;
    return COL_SERIES + (k < 0 ? k + EMA_PLOT_N_COLORS : k);
}

static int marker_code(int m)
{
    return marker_glyph[(m < 0 || m >= EMA_PLOT_MARKER_COUNT) ? 0 : m];
}

/* ".svg" -> svgcairo, ".png" -> pngcairo, else NULL. */
static const char *device_for(const char *path)
{
    const char *dot = strrchr(path, '.');
    const char *slash = strrchr(path, '/');
    if (!dot || (slash && dot < slash))
        return NULL;
    if (strcasecmp(dot, ".svg") == 0)
        return "svgcairo";
    if (strcasecmp(dot, ".png") == 0)
        return "pngcairo";
    return NULL;
}

/* Open the output, make a fresh PLplot stream writing to its temporary file, and initialise it.
 * On success the caller draws, then calls end_page(). */
typedef struct page {
    ema_outfile of;
    PLINT old_stream, stream;
} page;

static ema_status begin_page(page *pg, const char *path, int w, int h, ema_error *err)
{
    const char *dev = path ? device_for(path) : NULL;
    if (!dev)
        return ema_fail(err, EMA_EINVAL, "%s: expected a file name ending in .svg or .png",
                        path ? path : "(null)");
    if (w < 200 || w > 8000 || h < 200 || h > 8000)
        return ema_fail(err, EMA_EINVAL, "%s: plot size %d x %d px: expected 200..8000 each", path,
                        w, h);
    ema_status st = ema_outfile_open(&pg->of, path, err);
    if (st)
        return st;
    pthread_mutex_lock(&plot_mutex);
    plgstrm(&pg->old_stream);
    plmkstrm(&pg->stream);
    plsdev(dev);
    plsfnam(pg->of.tmp_path);
    plspage(0, 0, w, h, 0, 0);
    plscmap0n(N_COL0);
    plscol0(COL_BG, 255, 255, 255);
    plscol0(COL_AXES, 0, 0, 0);
    for (int i = 0; i < EMA_PLOT_N_COLORS; i++)
        plscol0(COL_SERIES + i, palette[i][0], palette[i][1], palette[i][2]);
    plscol0(COL_GRID, 225, 225, 225);
    plscol0(COL_NAN, 190, 190, 190);
    plscol0(COL_WHITE, 255, 255, 255);
    plscolbg(255, 255, 255);
    plinit();
    pladv(0);
    plschr(0, 1.0);
    return EMA_OK;
}

static ema_status end_page(page *pg, ema_error *err)
{
    plend1();
    plsstrm(pg->old_stream);
    pthread_mutex_unlock(&plot_mutex);
    struct stat sb;
    if (stat(pg->of.tmp_path, &sb) != 0 || sb.st_size == 0) {
        ema_outfile_abort(&pg->of);
        return ema_fail(err, EMA_EIO, "%s: the plot driver wrote nothing", pg->of.path);
    }
    return ema_outfile_commit(&pg->of, err);
}

/* ---- panels ---- */

typedef struct range {
    double lo, hi;
} range;

static int usable(double v, int log_axis)
{
    return isfinite(v) && (!log_axis || v > 0);
}

static double tr(double v, int log_axis)
{
    return log_axis ? log10(v) : v;
}

/* Range of the transformed data of the series on one axis (which: 0 = x, 1 = y, 2 = y2). */
static int data_range(const ema_plot_panel *p, int which, int log_axis, range *r)
{
    int any = 0;
    r->lo = INFINITY;
    r->hi = -INFINITY;
    for (size_t s = 0; s < p->n_series; s++) {
        const ema_plot_series *se = &p->series[s];
        if (which == 1 && se->right_axis)
            continue;
        if (which == 2 && !se->right_axis)
            continue;
        int ylog = se->right_axis ? p->y2log : p->ylog;
        for (size_t i = 0; i < se->n; i++) {
            if (!usable(se->x[i], p->xlog) || !usable(se->y[i], ylog))
                continue;
            double v = which == 0 ? tr(se->x[i], p->xlog) : tr(se->y[i], ylog);
            if (v < r->lo)
                r->lo = v;
            if (v > r->hi)
                r->hi = v;
            any = 1;
        }
    }
    return any;
}

/* Final range of an axis: the given limits when usable, else the data with a margin. */
static range axis_range(const ema_plot_panel *p, int which, int log_axis, double lo, double hi,
                        double margin)
{
    range r;
    if (usable(lo, log_axis) && usable(hi, log_axis) && lo < hi) {
        r.lo = tr(lo, log_axis);
        r.hi = tr(hi, log_axis);
        return r;
    }
    if (!data_range(p, which, log_axis, &r)) {
        r.lo = 0;
        r.hi = 1;
        return r;
    }
    double span = r.hi - r.lo;
    if (!(span > 1e-12 * (fabs(r.hi) + fabs(r.lo))) || span == 0) {
        double d = log_axis ? 0.5 : (fabs(r.lo) > 0 ? 0.1 * fabs(r.lo) : 1.0);
        r.lo -= d;
        r.hi += d;
        return r;
    }
    r.lo -= margin * span;
    r.hi += margin * span;
    return r;
}

/* A tick interval of 1, 2 or 5 times a power of ten giving at most max_ticks intervals over span;
 * 0 (PLplot's own choice) for a log axis. */
static double tick_step(double span, double max_ticks, int log_axis)
{
    if (log_axis || !(span > 0) || !isfinite(span))
        return 0;
    if (max_ticks < 1)
        max_ticks = 1;
    double raw = span / max_ticks, p10 = pow(10, floor(log10(raw))), m = raw / p10;
    double step = m <= 1 ? 1 : m <= 2 ? 2 : m <= 5 ? 5 : 10;
    return step * p10;
}

static void draw_line(const ema_plot_series *se, int xlog, int ylog, PLFLT *bx, PLFLT *by)
{
    size_t m = 0;
    for (size_t i = 0; i <= se->n; i++) {
        int ok = i < se->n && usable(se->x[i], xlog) && usable(se->y[i], ylog);
        if (ok) {
            bx[m] = tr(se->x[i], xlog);
            by[m] = tr(se->y[i], ylog);
            m++;
        }
        if (!ok || i == se->n) {
            if (m >= 2)
                plline((PLINT)m, bx, by);
            m = 0;
        }
    }
}

static void draw_markers(const ema_plot_series *se, int xlog, int ylog, PLFLT *bx, PLFLT *by)
{
    size_t m = 0;
    for (size_t i = 0; i < se->n; i++)
        if (usable(se->x[i], xlog) && usable(se->y[i], ylog)) {
            bx[m] = tr(se->x[i], xlog);
            by[m] = tr(se->y[i], ylog);
            m++;
        }
    if (m)
        plsym((PLINT)m, bx, by, marker_code(se->marker));
}

static void draw_series(const ema_plot_panel *p, int right, PLFLT *bx, PLFLT *by)
{
    for (size_t s = 0; s < p->n_series; s++) {
        const ema_plot_series *se = &p->series[s];
        if (!se->right_axis != !right)
            continue;
        int ylog = right ? p->y2log : p->ylog;
        plcol0(series_color(se->color));
        if (se->style != EMA_PLOT_MARKERS) {
            pllsty(se->dashed ? 3 : 1);
            plwidth(1.6);
            draw_line(se, p->xlog, ylog, bx, by);
            pllsty(1);
        }
        if (se->style != EMA_PLOT_LINE) {
            plwidth(1.2);
            plssym(0, 1.1);
            draw_markers(se, p->xlog, ylog, bx, by);
        }
    }
    plwidth(1.0);
}

static void draw_legend(const ema_plot_panel *p)
{
    enum { MAXL = 32 };
    PLINT opt[MAXL], tcol[MAXL], lcol[MAXL], lsty[MAXL], scol[MAXL], snum[MAXL];
    PLINT bcol[MAXL], bpat[MAXL];
    PLFLT lwid[MAXL], sscale[MAXL], bscale[MAXL], bwid[MAXL];
    const char *text[MAXL], *sym[MAXL];
    char symbuf[MAXL][16];
    int n = 0;
    for (size_t s = 0; s < p->n_series && n < MAXL; s++) {
        const ema_plot_series *se = &p->series[s];
        if (!se->label || !se->label[0])
            continue;
        opt[n] = 0;
        if (se->style != EMA_PLOT_MARKERS)
            opt[n] |= PL_LEGEND_LINE;
        if (se->style != EMA_PLOT_LINE)
            opt[n] |= PL_LEGEND_SYMBOL;
        int c = series_color(se->color);
        tcol[n] = COL_AXES;
        lcol[n] = scol[n] = c;
        lsty[n] = se->dashed ? 3 : 1;
        lwid[n] = 1.6;
        sscale[n] = 1.0;
        snum[n] = se->style == EMA_PLOT_LINE_MARKERS ? 2 : 1;
        snprintf(symbuf[n], sizeof symbuf[n], "#(%d)", marker_code(se->marker));
        sym[n] = symbuf[n];
        text[n] = se->label;
        bcol[n] = 0;
        bpat[n] = 0;
        bscale[n] = 0;
        bwid[n] = 0;
        n++;
    }
    if (!n)
        return;
    PLFLT lw, lh;
    pllegend(&lw, &lh, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX,
             PL_POSITION_TOP | PL_POSITION_RIGHT | PL_POSITION_INSIDE, 0.01, 0.02, 0.05, COL_BG,
             COL_AXES, 1, 0, 0, n, opt, 0.6, 0.8, 1.6, 0.0, tcol, text, bcol, bpat, bscale, bwid,
             lcol, lsty, lwid, scol, sscale, snum, sym);
}

static ema_status check_panels(const char *path, const ema_plot_panel *panels, size_t n,
                               ema_error *err)
{
    if (!panels || n == 0)
        return ema_fail(err, EMA_EINVAL, "%s: no panel to draw", path ? path : "(null)");
    if (n > 32)
        return ema_fail(err, EMA_EINVAL, "%s: %zu panels: at most 32", path, n);
    for (size_t k = 0; k < n; k++) {
        const ema_plot_panel *p = &panels[k];
        if (p->n_series && !p->series)
            return ema_fail(err, EMA_EINVAL, "%s: panel %zu: %zu series but no array", path, k,
                            p->n_series);
        for (size_t s = 0; s < p->n_series; s++) {
            const ema_plot_series *se = &p->series[s];
            if (se->n && (!se->x || !se->y))
                return ema_fail(err, EMA_EINVAL, "%s: panel %zu, series %zu: no data arrays", path,
                                k, s);
            if (se->n > 100000000)
                return ema_fail(err, EMA_EINVAL, "%s: panel %zu, series %zu: %zu points: too many",
                                path, k, s, se->n);
            if (se->style < EMA_PLOT_LINE || se->style > EMA_PLOT_LINE_MARKERS)
                return ema_fail(err, EMA_EINVAL, "%s: panel %zu, series %zu: unknown style %d",
                                path, k, s, se->style);
        }
    }
    return EMA_OK;
}

static int uses_right_axis(const ema_plot_panel *p)
{
    for (size_t s = 0; s < p->n_series; s++)
        if (p->series[s].right_axis)
            return 1;
    return 0;
}

static int only_lines(const ema_plot_panel *p)
{
    for (size_t s = 0; s < p->n_series; s++)
        if (p->series[s].style != EMA_PLOT_LINE)
            return 0;
    return 1;
}

static void draw_panel(const ema_plot_panel *p, double vy0, double vy1, double vx0, double vx1,
                       double page_w_mm, double page_h_mm, PLFLT *bx, PLFLT *by)
{
    int right = uses_right_axis(p);
    double xmargin = only_lines(p) ? 0.0 : 0.04;
    range xr = axis_range(p, 0, p->xlog, p->xmin, p->xmax, xmargin);
    range yr = axis_range(p, 1, p->ylog, p->ymin, p->ymax, 0.06);
    range y2r = axis_range(p, 2, p->y2log, p->y2min, p->y2max, 0.06);
    if (p->equal_aspect && !p->xlog && !p->ylog) {
        double wmm = (vx1 - vx0) * page_w_mm, hmm = (vy1 - vy0) * page_h_mm;
        double sx = (xr.hi - xr.lo) / wmm, sy = (yr.hi - yr.lo) / hmm;
        double sc = sx > sy ? sx : sy;
        double cx = 0.5 * (xr.lo + xr.hi), cy = 0.5 * (yr.lo + yr.hi);
        xr.lo = cx - 0.5 * sc * wmm;
        xr.hi = cx + 0.5 * sc * wmm;
        yr.lo = cy - 0.5 * sc * hmm;
        yr.hi = cy + 0.5 * sc * hmm;
    }
    plvpor(vx0, vx1, vy0, vy1);
    plwind(xr.lo, xr.hi, yr.lo, yr.hi);
    char xopt[16], yopt[16];
    snprintf(xopt, sizeof xopt, "bcnst%s", p->xlog ? "l" : "");
    snprintf(yopt, sizeof yopt, "b%snstv%s", right ? "" : "c", p->ylog ? "l" : "");
    /* Ticks: labels need about 7 character heights across, 2 up. */
    PLFLT def_ht, ht;
    plgchr(&def_ht, &ht);
    double wmm = (vx1 - vx0) * page_w_mm, hmm = (vy1 - vy0) * page_h_mm;
    double xt = tick_step(xr.hi - xr.lo, wmm / (7.0 * ht), p->xlog);
    double yt = tick_step(yr.hi - yr.lo, hmm / (2.0 * ht), p->ylog);
    plcol0(COL_GRID);
    plbox(p->xlog ? "gh" : "g", xt, 0, p->ylog ? "gh" : "g", yt, 0);
    draw_series(p, 0, bx, by);
    plcol0(COL_AXES);
    plbox(xopt, xt, 0, yopt, yt, 0);
    plschr(0, 1.05);
    pllab(p->xlabel ? p->xlabel : "", p->ylabel ? p->ylabel : "", "");
    if (p->title && p->title[0])
        plmtex("t", 1.0, 0.5, 0.5, p->title);
    plschr(0, 1.0);
    if (right) {
        plwind(xr.lo, xr.hi, y2r.lo, y2r.hi);
        draw_series(p, 1, bx, by);
        plcol0(COL_AXES);
        char y2opt[16];
        snprintf(y2opt, sizeof y2opt, "cmstv%s", p->y2log ? "l" : "");
        plbox("", 0, 0, y2opt, tick_step(y2r.hi - y2r.lo, hmm / (2.0 * ht), p->y2log), 0);
        if (p->y2label)
            plmtex("r", 5.0, 0.5, 0.5, p->y2label);
        plwind(xr.lo, xr.hi, yr.lo, yr.hi);
    }
    draw_legend(p);
}

ema_status ema_plot_panels(const char *path, const ema_plot_panel *panels, size_t n_panels,
                           int width_px, int height_px, ema_error *err)
{
    ema_status st = check_panels(path, panels, n_panels, err);
    if (st)
        return st;
    size_t nmax = 2;
    int any_right = 0;
    double hsum = 0;
    for (size_t k = 0; k < n_panels; k++) {
        for (size_t s = 0; s < panels[k].n_series; s++)
            if (panels[k].series[s].n > nmax)
                nmax = panels[k].series[s].n;
        any_right |= uses_right_axis(&panels[k]);
        hsum += panels[k].height > 0 ? panels[k].height : 1.0;
    }
    PLFLT *bx = ema_calloc(nmax, sizeof *bx), *by = ema_calloc(nmax, sizeof *by);
    if (!bx || !by) {
        free(bx);
        free(by);
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    }
    page pg;
    if ((st = begin_page(&pg, path, width_px, height_px, err))) {
        free(bx);
        free(by);
        return st;
    }
    PLFLT xmin_mm, xmax_mm, ymin_mm, ymax_mm, def_ht, ht;
    plgspa(&xmin_mm, &xmax_mm, &ymin_mm, &ymax_mm);
    plgchr(&def_ht, &ht);
    double pw = xmax_mm - xmin_mm, ph = ymax_mm - ymin_mm;
    /* Margins in character heights: left 7 (tick labels and y label), right 2 or 7, top 2.5
     * (title), bottom 4 (tick labels and x label). */
    double cw = ht / pw, chh = ht / ph;
    double vx0 = 8.0 * cw, vx1 = 1.0 - (any_right ? 8.0 : 2.5) * cw;
    double top = 1.0 - 0.5 * chh;
    for (size_t k = 0; k < n_panels; k++) {
        const ema_plot_panel *p = &panels[k];
        double slot = (1.0 - 1.0 * chh) * (p->height > 0 ? p->height : 1.0) / hsum;
        double t_m = (p->title && p->title[0] ? 2.5 : 1.0) * chh;
        double b_m = (p->xlabel && p->xlabel[0] ? 4.2 : 2.5) * chh;
        double y1 = top - t_m, y0 = top - slot + b_m;
        if (y0 >= y1 - chh)
            y0 = y1 - chh;
        draw_panel(p, y0, y1, vx0, vx1, pw, ph, bx, by);
        top -= slot;
    }
    free(bx);
    free(by);
    return end_page(&pg, err);
}

/* ---- heatmap ---- */

static void fill_rect(double x0, double y0, double x1, double y1)
{
    PLFLT x[4] = {x0, x1, x1, x0}, y[4] = {y0, y0, y1, y1};
    plfill(4, x, y);
}

ema_status ema_plot_heatmap(const char *path, const char *title, const double *values,
                            size_t n_rows, size_t n_cols, const char *const *row_labels,
                            const char *const *col_labels, const char *xlabel,
                            const char *ylabel, int annotate, int width_px, int height_px,
                            ema_error *err)
{
    if (!values || n_rows == 0 || n_cols == 0)
        return ema_fail(err, EMA_EINVAL, "%s: empty matrix to draw", path ? path : "(null)");
    if (n_rows > 2000 || n_cols > 2000)
        return ema_fail(err, EMA_EINVAL, "%s: %zu x %zu matrix: at most 2000 x 2000", path,
                        n_rows, n_cols);
    size_t maxlab = 3;
    for (size_t i = 0; row_labels && i < n_rows; i++)
        if (row_labels[i] && strlen(row_labels[i]) > maxlab)
            maxlab = strlen(row_labels[i]);
    if (maxlab > 24)
        maxlab = 24;
    size_t maxcol = 3;
    for (size_t j = 0; col_labels && j < n_cols; j++)
        if (col_labels[j] && strlen(col_labels[j]) > maxcol)
            maxcol = strlen(col_labels[j]);
    if (maxcol > 24)
        maxcol = 24;
    if (width_px <= 0 && height_px <= 0) {
        size_t cell = n_rows > n_cols ? n_rows : n_cols;
        cell = cell <= 10 ? 56 : cell <= 24 ? 44 : cell <= 40 ? 30 : 14;
        size_t w = 200 + 9 * maxlab + cell * n_cols, h = 150 + cell * n_rows;
        width_px = (int)(w < 500 ? 500 : w > 2400 ? 2400 : w);
        height_px = (int)(h < 400 ? 400 : h > 2400 ? 2400 : h);
    } else if (width_px <= 0 || height_px <= 0) {
        return ema_fail(err, EMA_EINVAL, "%s: give both plot width and height, or neither", path);
    }
    double vmin = INFINITY, vmax = -INFINITY;
    for (size_t i = 0; i < n_rows * n_cols; i++)
        if (isfinite(values[i])) {
            if (values[i] < vmin)
                vmin = values[i];
            if (values[i] > vmax)
                vmax = values[i];
        }
    if (!(vmin <= vmax) || (vmin >= 0 && vmax <= 1)) {
        vmin = 0;
        vmax = 1;
    } else if (vmax == vmin) {
        vmin -= 0.5;
        vmax += 0.5;
    }
    page pg;
    ema_status st = begin_page(&pg, path, width_px, height_px, err);
    if (st)
        return st;
    /* cmap1: white to dark blue. */
    PLFLT pos[3] = {0, 0.5, 1}, r[3] = {1, 0.42, 0.03}, g[3] = {1, 0.68, 0.19},
          b[3] = {1, 0.84, 0.42};
    plscmap1n(256);
    plscmap1l(1, 3, pos, r, g, b, NULL);
    PLFLT xmin_mm, xmax_mm, ymin_mm, ymax_mm, def_ht, ht;
    plgspa(&xmin_mm, &xmax_mm, &ymin_mm, &ymax_mm);
    plgchr(&def_ht, &ht);
    double cw = ht / (xmax_mm - xmin_mm), chh = ht / (ymax_mm - ymin_mm);
    double vx0 = (4.0 + 0.75 * (double)maxlab) * cw, vx1 = 1.0 - 9.0 * cw;
    /* Column labels turn vertical when they do not fit across a column. */
    double col_w_mm = (vx1 - vx0) * (xmax_mm - xmin_mm) / (double)n_cols;
    int vertical = col_w_mm < 0.75 * (double)(maxcol + 1) * ht;
    double bottom = vertical ? 3.5 + 0.75 * (double)maxcol : 5.0;
    double vy0 = bottom * chh, vy1 = 1.0 - (title && title[0] ? 3.0 : 1.0) * chh;
    double nr = (double)n_rows, nc = (double)n_cols;
    plvpor(vx0, vx1, vy0, vy1);
    plwind(0, nc, 0, nr);
    double cell_mm = fmin((vx1 - vx0) * (xmax_mm - xmin_mm) / nc,
                          (vy1 - vy0) * (ymax_mm - ymin_mm) / nr);
    double txt = fmin(1.0, cell_mm / (4.0 * ht));
    for (size_t j = 0; j < n_cols; j++)
        for (size_t i = 0; i < n_rows; i++) {
            double v = values[i + j * n_rows];
            double y1 = nr - (double)i, y0 = y1 - 1;
            if (!isfinite(v)) {
                plcol0(COL_NAN);
            } else {
                double t = (v - vmin) / (vmax - vmin);
                plcol1(t < 0 ? 0 : t > 1 ? 1 : t);
            }
            fill_rect((double)j, y0, (double)j + 1, y1);
            if (annotate && isfinite(v) && txt > 0.3) {
                char buf[32];
                snprintf(buf, sizeof buf, "%.2f", v);
                double t = (v - vmin) / (vmax - vmin);
                plcol0(t > 0.55 ? COL_WHITE : COL_AXES);
                plschr(0, txt);
                plptex((double)j + 0.5, y0 + 0.5, 1, 0, 0.5, buf);
                plschr(0, 1.0);
            }
        }
    plcol0(COL_AXES);
    plbox("bc", 0, 0, "bc", 0, 0);
    double lab = fmin(1.0, fmax(0.5, cell_mm / (2.0 * ht)));
    plschr(0, lab);
    for (size_t j = 0; j < n_cols; j++) {
        char buf[32];
        const char *s = col_labels && col_labels[j] ? col_labels[j] : NULL;
        if (!s) {
            snprintf(buf, sizeof buf, "%zu", j + 1);
            s = buf;
        }
        if (vertical)
            plmtex("bv", 0.8, ((double)j + 0.5) / nc, 1.0, s);
        else
            plmtex("b", 1.5, ((double)j + 0.5) / nc, 0.5, s);
    }
    for (size_t i = 0; i < n_rows; i++) {
        char buf[32];
        const char *s = row_labels && row_labels[i] ? row_labels[i] : NULL;
        if (!s) {
            snprintf(buf, sizeof buf, "%zu", i + 1);
            s = buf;
        }
        plmtex("lv", 0.8, 1.0 - ((double)i + 0.5) / nr, 1.0, s);
    }
    plschr(0, 1.05);
    if (xlabel)
        plmtex("b", bottom - 1.6, 0.5, 0.5, xlabel);
    if (ylabel)
        plmtex("l", 1.6 + 0.75 * (double)maxlab * lab, 0.5, 0.5, ylabel);
    if (title && title[0])
        plmtex("t", 1.2, 0.5, 0.5, title);
    plschr(0, 1.0);
    /* Colour bar on the right. */
    plvpor(vx1 + 1.5 * cw, vx1 + 3.0 * cw, vy0, vy1);
    plwind(0, 1, vmin, vmax);
    for (int k = 0; k < 128; k++) {
        double a = vmin + (vmax - vmin) * k / 128.0, c = vmin + (vmax - vmin) * (k + 1) / 128.0;
        plcol1((k + 0.5) / 128.0);
        fill_rect(0, a, 1, c);
    }
    plcol0(COL_AXES);
    plbox("bc", 0, 0, "bcmstv", 0, 0);
    return end_page(&pg, err);
}

int ema_plot_available(void)
{
    return 1;
}

#else /* !EMA_HAVE_PLPLOT */

ema_status ema_plot_panels(const char *path, const ema_plot_panel *panels, size_t n_panels,
                           int width_px, int height_px, ema_error *err)
{
    return ema_fail(err, EMA_EINVAL, "%s: built without PLplot", path ? path : "plot");
}

ema_status ema_plot_heatmap(const char *path, const char *title, const double *values,
                            size_t n_rows, size_t n_cols, const char *const *row_labels,
                            const char *const *col_labels, const char *xlabel,
                            const char *ylabel, int annotate, int width_px, int height_px,
                            ema_error *err)
{
    return ema_fail(err, EMA_EINVAL, "%s: built without PLplot", path ? path : "plot");
}

int ema_plot_available(void)
{
    return 0;
}

#endif

void ema_plot_log_limits(const double *x, const double *y, size_t n, double xlo, double xhi,
                         double fill, double max_decades, double *lo, double *hi)
{
    double a = INFINITY, b = 0;
    for (size_t i = 0; i < n; i++) {
        if ((isfinite(xlo) && !(x[i] >= xlo)) || (isfinite(xhi) && !(x[i] <= xhi)))
            continue;
        if (isfinite(y[i]) && y[i] > 0) {
            a = fmin(a, y[i]);
            b = fmax(b, y[i]);
        }
    }
    *lo = *hi = NAN;
    if (!(b > 0))
        return;
    if (!(fill > 0 && fill <= 1))
        fill = 1;
    if (!(max_decades > 0))
        max_decades = 6;
    double l0 = fmax(log10(a), log10(b) - max_decades), l1 = log10(b);
    if (!(l1 - l0 > 1e-3)) /* a flat curve: one decade around it */
        l0 = l1 - 0.5, l1 += 0.5;
    double margin = 0.04 * (l1 - l0);
    l0 -= margin;
    double top = l0 + (l1 - l0) / fill;
    *lo = pow(10, l0);
    *hi = pow(10, top);
}
