/* The report's plots, drawn from the stage files only (see docs/report.md). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "ema/campaign.h"
#include "ema/plot.h"
#include "ema/report.h"
#include "ema/tire.h"
#include "ema/uff.h"
#include "internal.h"
#include "json_util.h"
#include "report_private.h"

/* ---------------------------------------------------------------------------------------------
 * Reading the stage files back.
 * ------------------------------------------------------------------------------------------- */

void ema_rp_csv_free(csv *c)
{
    if (!c)
        return;
    for (size_t r = 0; r < c->n_rows; r++)
        free(c->rows[r]);
    free(c->rows);
    free(c->head);
    free(c->buf);
    free(c);
}

ema_status ema_rp_read_text(const char *path, char **out, size_t *len, ema_error *err)
{
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return ema_fail(err, EMA_EIO, "%s: cannot open: %s", path, strerror(errno));
    size_t cap = 1 << 16, n = 0;
    char *b = malloc(cap);
    while (b) {
        if (n + 1 >= cap) {
            char *nb = realloc(b, cap * 2);
            if (!nb) {
                free(b);
                b = NULL;
                break;
            }
            b = nb;
            cap *= 2;
        }
        size_t got = fread(b + n, 1, cap - n - 1, fp);
        n += got;
        if (got == 0)
            break;
    }
    int bad = ferror(fp);
    fclose(fp);
    if (!b)
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    if (bad) {
        free(b);
        return ema_fail(err, EMA_EIO, "%s: read error", path);
    }
    b[n] = '\0';
    *out = b;
    if (len)
        *len = n;
    return EMA_OK;
}

static size_t split(char *line, char **cells, size_t cap)
{
    size_t n = 0;
    for (char *p = line;;) {
        char *c = strchr(p, ',');
        if (n < cap)
            cells[n] = p;
        n++;
        if (!c)
            break;
        *c = '\0';
        p = c + 1;
    }
    return n;
}

ema_status ema_rp_csv_read(const char *path, csv **out, ema_error *err)
{
    *out = NULL;
    csv *c = calloc(1, sizeof *c);
    if (!c)
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    ema_status st = ema_rp_read_text(path, &c->buf, NULL, err);
    if (st) {
        free(c);
        return st;
    }
    size_t n_lines = 0;
    for (char *p = c->buf; *p; p++)
        n_lines += *p == '\n';
    char **lines = ema_calloc(n_lines + 1, sizeof *lines);
    if (!lines) {
        ema_rp_csv_free(c);
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    }
    size_t nl = 0;
    for (char *p = c->buf; *p;) {
        char *e = strchr(p, '\n');
        if (e)
            *e = '\0';
        size_t l = strlen(p);
        if (l && p[l - 1] == '\r')
            p[l - 1] = '\0';
        if (*p)
            lines[nl++] = p;
        if (!e)
            break;
        p = e + 1;
    }
    if (nl == 0) {
        free(lines);
        ema_rp_csv_free(c);
        return ema_fail(err, EMA_EFORMAT, "%s: empty file", path);
    }
    size_t nc = 1;
    for (char *p = lines[0]; *p; p++)
        nc += *p == ',';
    c->n_cols = nc;
    c->head = ema_calloc(nc, sizeof *c->head);
    c->rows = ema_calloc(nl, sizeof *c->rows);
    if (!c->head || !c->rows) {
        free(lines);
        ema_rp_csv_free(c);
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    }
    split(lines[0], c->head, nc);
    for (size_t i = 1; i < nl; i++) {
        char **row = ema_calloc(nc, sizeof *row);
        if (!row) {
            free(lines);
            ema_rp_csv_free(c);
            return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
        }
        static char empty[1] = "";
        for (size_t j = 0; j < nc; j++)
            row[j] = empty;
        split(lines[i], row, nc);
        c->rows[c->n_rows++] = row;
    }
    free(lines);
    *out = c;
    return EMA_OK;
}

int ema_rp_csv_col(const csv *c, const char *name)
{
    for (size_t j = 0; j < c->n_cols; j++)
        if (strcmp(c->head[j], name) == 0)
            return (int)j;
    return -1;
}

double ema_rp_cell_num(const char *s)
{
    char *end;
    double v = strtod(s, &end);
    return end == s ? NAN : v;
}

int ema_rp_file_exists(const char *dir, const char *name)
{
    char path[PATH_CAP];
    struct stat sb;
    ema_rp_join(path, sizeof path, dir, name);
    return stat(path, &sb) == 0 && S_ISREG(sb.st_mode);
}

/* ---------------------------------------------------------------------------------------------
 * Plots drawn from the stage files.
 * ------------------------------------------------------------------------------------------- */

ema_status ema_rp_draw_frf(const char *path, void *vctx, ema_error *err)
{
    frf_plot *c = vctx;
    const ema_frf_set *m = c->meas;
    size_t n = m->n_freq;
    double *buf = ema_calloc(n * 14, sizeof *buf);
    if (!buf)
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    double *fx = buf, *mdb = buf + n, *mph = buf + 2 * n, *sdb = buf + 3 * n, *sph = buf + 4 * n,
           *coh = buf + 5 * n;
    for (size_t k = 0; k < n; k++) {
        double complex h = m->h[k + c->i * n];
        fx[k] = ema_frf_set_freq(m, k);
        mdb[k] = cabs(h) > 0 ? 20 * log10(cabs(h)) : NAN;
        mph[k] = carg(h) * 180 / M_PI;
        coh[k] = m->coherence ? m->coherence[k + c->i * n] : NAN;
        if (c->syn) {
            double complex s = c->syn->h[k + c->i * n];
            sdb[k] = cabs(s) > 0 ? 20 * log10(cabs(s)) : NAN;
            sph[k] = carg(s) * 180 / M_PI;
        }
    }
    ema_plot_series s1[2], s2[2], s3[1];
    memset(s1, 0, sizeof s1);
    memset(s2, 0, sizeof s2);
    memset(s3, 0, sizeof s3);
    s1[0] = (ema_plot_series){fx, mdb, n, "measured", EMA_PLOT_LINE, 1, 0, 0, 0};
    s1[1] = (ema_plot_series){fx, sdb, c->syn ? n : 0, "synthesised from the modes",
                              EMA_PLOT_LINE, 2, 0, 0, 1};
    /* Phase lines break where the phase wraps through +-180 degrees. */
    double *px = buf + 6 * n, *py = buf + 8 * n, *sx2 = buf + 10 * n, *sy2 = buf + 12 * n;
    size_t np = 0, nq = 0;
    for (size_t k = 0; k < n; k++) {
        if (k && fabs(mph[k] - mph[k - 1]) > 180)
            px[np] = fx[k], py[np++] = NAN;
        px[np] = fx[k], py[np++] = mph[k];
    }
    for (size_t k = 0; c->syn && k < n; k++) {
        if (k && fabs(sph[k] - sph[k - 1]) > 180)
            sx2[nq] = fx[k], sy2[nq++] = NAN;
        sx2[nq] = fx[k], sy2[nq++] = sph[k];
    }
    s2[0] = (ema_plot_series){px, py, np, NULL, EMA_PLOT_LINE, 1, 0, 0, 0};
    s2[1] = (ema_plot_series){sx2, sy2, nq, NULL, EMA_PLOT_LINE, 2, 0, 0, 1};
    s3[0] = (ema_plot_series){fx, coh, m->coherence ? n : 0, NULL, EMA_PLOT_LINE, 3, 0, 0, 0};
    char ylab[96];
    snprintf(ylab, sizeof ylab, "|H| (dB re 1 %s)", c->unit);
    double x0 = fx[0], x1 = fx[n - 1];
    ema_plot_panel p[3];
    memset(p, 0, sizeof p);
    p[0] = (ema_plot_panel){c->title, NULL, ylab, NULL, 0, 0, 0, 0, x0, x1, NAN, NAN, NAN, NAN,
                            s1, 2, 2.0};
    p[1] = (ema_plot_panel){NULL, NULL, "Phase (deg)", NULL, 0, 0, 0, 0, x0, x1, -180, 180, NAN,
                            NAN, s2, 2, 1.1};
    p[2] = (ema_plot_panel){NULL, "Frequency (Hz)", "Coherence (-)", NULL, 0, 0, 0, 0, x0, x1,
                            0, 1.02, NAN, NAN, s3, 1, 0.9};
    ema_status st = ema_plot_panels(path, p, 3, 1100, 820, err);
    free(buf);
    return st;
}

ema_status ema_rp_draw_stab(const char *path, void *vctx, ema_error *err)
{
    stab_plot *c = vctx;
    const csv *t = c->poles;
    int co = ema_rp_csv_col(t, "order"), cf = ema_rp_csv_col(t, "frequency_hz"), cc = ema_rp_csv_col(t, "class");
    if (co < 0 || cf < 0 || cc < 0)
        return ema_fail(err, EMA_EFORMAT, "stabilization.csv: expected columns order, "
                        "frequency_hz, class");
    size_t np = t->n_rows, n = c->set->n_freq, nm = c->ms->n_modes;
    double *px = ema_calloc(np + 1, sizeof *px), *py = ema_calloc(np + 1, sizeof *py);
    double *fx = ema_calloc(n, sizeof *fx), *mif = ema_calloc(n, sizeof *mif);
    double *mx = ema_calloc(2 * nm + 1, sizeof *mx), *my = ema_calloc(2 * nm + 1, sizeof *my);
    ema_plot_series *ser = ema_calloc(5 + nm, sizeof *ser);
    ema_status st = EMA_OK;
    if (!px || !py || !fx || !mif || !mx || !my || !ser) {
        st = ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
        goto done;
    }
    static const char *const names[] = {"new", "freq", "freq+damp", "stable"};
    static const char *const labels[] = {"new pole", "frequency stable",
                                         "frequency + damping stable", "stable (f, zeta, MAC)"};
    static const int markers[] = {EMA_PLOT_MARKER_DOT, EMA_PLOT_MARKER_CROSS,
                                  EMA_PLOT_MARKER_PLUS, EMA_PLOT_MARKER_CIRCLE};
    static const int colors[] = {7, 1, 2, 4};
    size_t start[5] = {0}, k = 0;
    double omax = 1;
    for (int cls = 0; cls < 4; cls++) {
        start[cls] = k;
        for (size_t i = 0; i < np; i++)
            if (strcmp(t->rows[i][cc], names[cls]) == 0) {
                px[k] = ema_rp_cell_num(t->rows[i][cf]);
                py[k] = ema_rp_cell_num(t->rows[i][co]);
                if (py[k] > omax)
                    omax = py[k];
                k++;
            }
    }
    start[4] = k;
    for (int cls = 0; cls < 4; cls++)
        ser[cls] = (ema_plot_series){px + start[cls], py + start[cls], start[cls + 1] - start[cls],
                                     labels[cls], EMA_PLOT_MARKERS, colors[cls], markers[cls], 0,
                                     0};
    for (size_t j = 0; j < n; j++) {
        fx[j] = ema_frf_set_freq(c->set, j);
        for (size_t i = 0; i < c->set->n_frf; i++)
            mif[j] += cabs(c->set->h[j + i * n]);
    }
    ser[4] = (ema_plot_series){fx, mif, n, "sum of |H| (right axis)", EMA_PLOT_LINE, 0, 0, 1, 0};
    for (size_t r = 0; r < nm; r++) {
        mx[2 * r] = mx[2 * r + 1] = c->ms->modes[r].frequency_hz;
        my[2 * r] = 0;
        my[2 * r + 1] = omax + 1;
        ser[5 + r] = (ema_plot_series){mx + 2 * r, my + 2 * r, 2, r == 0 ? "selected mode" : NULL,
                                       EMA_PLOT_LINE, 3, 0, 0, 1};
    }
    ema_plot_panel pan;
    memset(&pan, 0, sizeof pan);
    pan.title = "Stabilization diagram";
    pan.xlabel = "Frequency (Hz)";
    pan.ylabel = "Model order (-)";
    pan.y2label = "Sum of |H| over the FRFs (FRF unit)";
    pan.y2log = 1;
    pan.xmin = c->ms->band_hz[0];
    pan.xmax = c->ms->band_hz[1];
    if (!(pan.xmax > pan.xmin))
        pan.xmin = pan.xmax = NAN;
    pan.ymin = 0;
    pan.ymax = omax + 1;
    /* the curve below the legend, over the band shown */
    ema_plot_log_limits(fx, mif, n, pan.xmin, pan.xmax, 0.55, 4, &pan.y2min, &pan.y2max);
    pan.series = ser;
    pan.n_series = 5 + nm;
    st = ema_plot_panels(path, &pan, 1, 1200, 720, err);
done:
    free(px), free(py), free(fx), free(mif), free(mx), free(my), free(ser);
    return st;
}

typedef struct ang_val {
    double a, u;
} ang_val;

static int cmp_ang(const void *x, const void *y)
{
    const ang_val *p = x, *q = y;
    return (p->a > q->a) - (p->a < q->a);
}

ema_status ema_rp_draw_ring(const char *path, void *vctx, ema_error *err)
{
    ring_plot *c = vctx;
    const ema_mode_set *ms = c->ms;
    const ema_mode *md = &ms->modes[c->k];
    size_t nd = ms->n_dof;
    /* The most real form of the shape: rotate by the phase that maximises sum Re(v)^2. */
    double complex s2 = 0;
    for (size_t j = 0; j < nd; j++)
        s2 += md->shape[j] * md->shape[j];
    double complex rot = cexp(-0.5 * I * carg(s2));
    ang_val *tr = ema_calloc(nd + 1, sizeof *tr), *sw = ema_calloc(nd + 1, sizeof *sw);
    const int NC = 181;
    double *buf = ema_calloc((size_t)(6 * NC) + 4 * (nd + 1), sizeof *buf);
    ema_status st = EMA_OK;
    if (!tr || !sw || !buf) {
        st = ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
        goto done;
    }
    size_t nt = 0, ns = 0;
    double umax = 0;
    for (size_t j = 0; j < nd; j++) {
        const ema_point *p = ema_mode_set_point(ms, ms->dof_node[j]);
        int dir = ms->dof_dir[j];
        if (!p || !isfinite(p->angle_deg) || (dir != EMA_DIR_RADIAL && dir != -EMA_DIR_RADIAL))
            continue;
        double u = creal(md->shape[j] * rot) * (dir < 0 ? -1 : 1);
        ang_val v = {fmod(fmod(p->angle_deg, 360) + 360, 360) * M_PI / 180, u};
        if (strcmp(p->part, "tread") == 0)
            tr[nt++] = v;
        else if (strcmp(p->part, "sidewall") == 0)
            sw[ns++] = v;
        else
            continue;
        if (fabs(u) > umax)
            umax = fabs(u);
    }
    qsort(tr, nt, sizeof *tr, cmp_ang);
    qsort(sw, ns, sizeof *sw, cmp_ang);
    double R = c->radius_m, Rs = 0.72 * R, Rr = 0.48 * R;
    double sc = umax > 0 ? 0.22 * R / umax : 0;
    double *cx = buf, *cy = cx + NC, *sx = cy + NC, *sy = sx + NC, *rx = sy + NC, *ry = rx + NC;
    double *tx = ry + NC, *ty = tx + nd + 1, *wx = ty + nd + 1, *wy = wx + nd + 1;
    for (int i = 0; i < NC; i++) {
        double a = 2 * M_PI * i / (NC - 1);
        cx[i] = R * cos(a), cy[i] = R * sin(a);
        sx[i] = Rs * cos(a), sy[i] = Rs * sin(a);
        rx[i] = Rr * cos(a), ry[i] = Rr * sin(a);
    }
    for (size_t i = 0; i < nt; i++) {
        double r = R + sc * tr[i].u;
        tx[i] = r * cos(tr[i].a), ty[i] = r * sin(tr[i].a);
    }
    if (nt > 2)
        tx[nt] = tx[0], ty[nt] = ty[0];
    for (size_t i = 0; i < ns; i++) {
        double r = Rs + sc * sw[i].u;
        wx[i] = r * cos(sw[i].a), wy[i] = r * sin(sw[i].a);
    }
    if (ns > 2)
        wx[ns] = wx[0], wy[ns] = wy[0];
    ema_plot_series ser[5];
    memset(ser, 0, sizeof ser);
    ser[0] = (ema_plot_series){cx, cy, (size_t)NC, "undeformed", EMA_PLOT_LINE, 7, 0, 0, 0};
    ser[1] = (ema_plot_series){sx, sy, (size_t)NC, NULL, EMA_PLOT_LINE, 7, 0, 0, 0};
    ser[2] = (ema_plot_series){rx, ry, (size_t)NC, NULL, EMA_PLOT_LINE, 0, 0, 0, 0};
    ser[3] = (ema_plot_series){tx, ty, nt > 2 ? nt + 1 : nt, "tread", EMA_PLOT_LINE_MARKERS, 1,
                               EMA_PLOT_MARKER_CIRCLE, 0, 0};
    ser[4] = (ema_plot_series){wx, wy, ns > 2 ? ns + 1 : ns, ns ? "sidewall" : NULL,
                               ns > 2 ? EMA_PLOT_LINE_MARKERS : EMA_PLOT_MARKERS, 2,
                               EMA_PLOT_MARKER_SQUARE, 0, 0};
    ema_plot_panel pan;
    memset(&pan, 0, sizeof pan);
    pan.title = c->title;
    pan.xlabel = "x (m)";
    pan.ylabel = "y (m)";
    pan.equal_aspect = 1;
    double L = 1.3 * R;
    pan.xmin = -L, pan.xmax = L, pan.ymin = -L, pan.ymax = L;
    pan.y2min = pan.y2max = NAN;
    pan.series = ser;
    pan.n_series = 5;
    st = ema_plot_panels(path, &pan, 1, 520, 560, err);
done:
    free(tr), free(sw), free(buf);
    return st;
}

ema_status ema_rp_draw_heat(const char *path, void *vctx, ema_error *err)
{
    heat_plot *c = vctx;
    size_t nr = c->t->n_rows, nc = c->col ? c->n_cols : c->t->n_cols - 1;
    double *v = ema_calloc(nr * nc + 1, sizeof *v);
    const char **rl = ema_calloc(nr + 1, sizeof *rl), **cl = ema_calloc(nc + 1, sizeof *cl);
    char (*rb)[40] = ema_calloc(nr + 1, sizeof *rb), (*cb)[40] = ema_calloc(nc + 1, sizeof *cb);
    ema_status st;
    if (!v || !rl || !cl || !rb || !cb) {
        st = ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
        goto done;
    }
    for (size_t i = 0; i < nr; i++) {
        snprintf(rb[i], sizeof rb[i], "%zu: %.1f Hz", i + 1, ema_rp_cell_num(c->t->rows[i][0]));
        rl[i] = rb[i];
        for (size_t j = 0; j < nc; j++)
            v[i + j * nr] = ema_rp_cell_num(c->t->rows[i][(c->col ? c->col[j] : j) + 1]);
    }
    for (size_t j = 0; j < nc; j++) {
        snprintf(cb[j], sizeof cb[j], "%.1f",
                 ema_rp_cell_num(c->t->head[(c->col ? c->col[j] : j) + 1]));
        cl[j] = cb[j];
    }
    st = ema_plot_heatmap(path, c->title, v, nr, nc, rl, cl, c->xlabel, c->ylabel, 1, 0, 0, err);
done:
    free(v), free(rl), free(cl), free(rb), free(cb);
    return st;
}

ema_status ema_rp_draw_tire(const char *path, void *vctx, ema_error *err)
{
    tire_plot *c = vctx;
    const csv *f = c->fit, *m = c->model;
    int cfam = ema_rp_csv_col(f, "family"), cn = ema_rp_csv_col(f, "n"), cm = ema_rp_csv_col(f, "measured_hz");
    int mn = ema_rp_csv_col(m, "n"), ms = ema_rp_csv_col(m, "f_same_hz"), mo = ema_rp_csv_col(m, "f_opposite_hz");
    if (cfam < 0 || cn < 0 || cm < 0 || mn < 0 || ms < 0 || mo < 0)
        return ema_fail(err, EMA_EFORMAT, "tire-fit.csv / tire-model.csv: unexpected columns");
    size_t nf = f->n_rows, nm = m->n_rows;
    double *b = ema_calloc(4 * nf + 3 * nm + 4, sizeof *b);
    if (!b)
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    double *sx = b, *sy = sx + nf, *ox = sy + nf, *oy = ox + nf, *x = oy + nf, *ys = x + nm,
           *yo = ys + nm;
    size_t ns = 0, no = 0;
    for (size_t i = 0; i < nf; i++) {
        int same = strcmp(f->rows[i][cfam], "same-direction") == 0;
        double n = ema_rp_cell_num(f->rows[i][cn]), hz = ema_rp_cell_num(f->rows[i][cm]);
        if (same)
            sx[ns] = n, sy[ns++] = hz;
        else
            ox[no] = n, oy[no++] = hz;
    }
    for (size_t i = 0; i < nm; i++) {
        x[i] = ema_rp_cell_num(m->rows[i][mn]);
        ys[i] = ema_rp_cell_num(m->rows[i][ms]);
        yo[i] = ema_rp_cell_num(m->rows[i][mo]);
    }
    ema_plot_series ser[4];
    memset(ser, 0, sizeof ser);
    ser[0] = (ema_plot_series){x, ys, nm, "model, same-direction", EMA_PLOT_LINE, 1, 0, 0, 0};
    ser[1] = (ema_plot_series){x, yo, nm, "model, opposite-direction", EMA_PLOT_LINE, 2, 0, 0, 1};
    ser[2] = (ema_plot_series){sx, sy, ns, "measured, same-direction", EMA_PLOT_MARKERS, 1,
                               EMA_PLOT_MARKER_CIRCLE, 0, 0};
    ser[3] = (ema_plot_series){ox, oy, no, "measured, opposite-direction", EMA_PLOT_MARKERS, 2,
                               EMA_PLOT_MARKER_SQUARE, 0, 0};
    ema_plot_panel pan;
    memset(&pan, 0, sizeof pan);
    pan.title = "Tire model against the test";
    pan.xlabel = "Circumferential wavenumber n (-)";
    pan.ylabel = "Natural frequency (Hz)";
    pan.xmin = -0.3;
    pan.xmax = nm ? x[nm - 1] + 0.3 : NAN;
    pan.ymin = pan.ymax = pan.y2min = pan.y2max = NAN;
    pan.series = ser;
    pan.n_series = 4;
    ema_status st = ema_plot_panels(path, &pan, 1, 1000, 620, err);
    free(b);
    return st;
}

ema_status ema_rp_draw_diag(const char *path, void *vctx, ema_error *err)
{
    diag_plot *c = vctx;
    size_t n = json_array_size(c->modes);
    double *b = ema_calloc(3 * n + 1, sizeof *b);
    if (!b)
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    double *x = b, *e0 = b + n, *e1 = b + 2 * n;
    const char *ext = NULL;
    for (size_t i = 0; i < n; i++) {
        json_t *o = json_array_get(c->modes, i), *v;
        x[i] = json_number_value(json_object_get(o, "order"));
        v = json_object_get(o, "baseline_error_pct");
        e0[i] = json_is_number(v) ? json_number_value(v) : NAN;
        v = json_object_get(o, "extension_error_pct");
        e1[i] = json_is_number(v) ? json_number_value(v) : NAN;
        if (!ext)
            ext = json_string_value(json_object_get(o, "extension"));
    }
    char lab[96];
    snprintf(lab, sizeof lab, "extension: %s", ext ? ext : "-");
    ema_plot_series ser[2];
    memset(ser, 0, sizeof ser);
    ser[0] = (ema_plot_series){x, e0, n, "baseline (the paper's model)", EMA_PLOT_LINE_MARKERS,
                               3, EMA_PLOT_MARKER_CIRCLE, 0, 0};
    ser[1] = (ema_plot_series){x, e1, n, lab, EMA_PLOT_LINE_MARKERS, 1, EMA_PLOT_MARKER_SQUARE,
                               0, 1};
    ema_plot_panel pan;
    memset(&pan, 0, sizeof pan);
    pan.title = "Frequency error per measured mode";
    pan.xlabel = "Measured mode (order)";
    pan.ylabel = "Model - measured (%)";
    pan.xmin = pan.xmax = pan.ymin = pan.ymax = pan.y2min = pan.y2max = NAN;
    pan.series = ser;
    pan.n_series = 2;
    ema_status st = ema_plot_panels(path, &pan, 1, 1000, 520, err);
    free(b);
    return st;
}
