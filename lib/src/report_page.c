/* The report's HTML page, built from the stage files only (see docs/report.md). */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "ema/campaign.h"
#include "ema/io.h"
#include "ema/modal.h"
#include "ema/plot.h"
#include "ema/report.h"
#include "ema/tire.h"
#include "ema/uff.h"
#include "internal.h"
#include "json_util.h"
#include "report_private.h"

/* ---------------------------------------------------------------------------------------------
 * HTML helpers.
 * ------------------------------------------------------------------------------------------- */

static void esc(FILE *fp, const char *s)
{
    for (; s && *s; s++) {
        switch (*s) {
        case '<': fputs("&lt;", fp); break;
        case '>': fputs("&gt;", fp); break;
        case '&': fputs("&amp;", fp); break;
        case '"': fputs("&quot;", fp); break;
        default: fputc(*s, fp);
        }
    }
}

static void note_box(FILE *fp, const char *text)
{
    fputs("<p class=\"note\">", fp);
    esc(fp, text);
    fputs("</p>\n", fp);
}

/* Copy an SVG file into the page: the XML prolog dropped, the fixed size replaced by the page
 * width, and every id (and reference to one) prefixed so that several plots can share a page. */
static ema_status inline_svg(FILE *fp, const char *path, const char *prefix, const char *alt,
                             ema_error *err)
{
    char *b;
    ema_status st = ema_rp_read_text(path, &b, NULL, err);
    if (st)
        return st;
    char *p = strstr(b, "<svg");
    char *tag_end = p ? strchr(p, '>') : NULL;
    if (!p || !tag_end) {
        free(b);
        return ema_fail(err, EMA_EFORMAT, "%s: not an SVG file", path);
    }
    /* The opening tag without width/height. */
    fputs("<svg class=\"plot\" role=\"img\"", fp);
    for (char *q = p + 4; q < tag_end;) {
        while (q < tag_end && *q == ' ')
            q++;
        char *eq = strchr(q, '=');
        if (!eq || eq > tag_end)
            break;
        char *v1 = strchr(eq, '"'), *v2 = v1 ? strchr(v1 + 1, '"') : NULL;
        if (!v1 || !v2 || v2 > tag_end)
            break;
        size_t kl = (size_t)(eq - q);
        if (!((kl == 5 && strncmp(q, "width", 5) == 0) ||
              (kl == 6 && strncmp(q, "height", 6) == 0)))
            fprintf(fp, " %.*s", (int)(v2 + 1 - q), q);
        q = v2 + 1;
    }
    fputs("><title>", fp);
    esc(fp, alt);
    fputs("</title>", fp);
    static const char *const pat[] = {"id=\"", "href=\"#", "url(#"};
    for (char *q = tag_end + 1; *q;) {
        int hit = -1;
        for (int k = 0; k < 3; k++)
            if (strncmp(q, pat[k], strlen(pat[k])) == 0)
                hit = k;
        if (hit >= 0) {
            fputs(pat[hit], fp);
            fputs(prefix, fp);
            fputc('-', fp);
            q += strlen(pat[hit]);
        } else {
            fputc(*q++, fp);
        }
    }
    fputc('\n', fp);
    free(b);
    return EMA_OK;
}

typedef ema_status (*draw_fn)(const char *path, void *ctx, ema_error *err);

/* Draw a plot as dir/name.svg and dir/name.png and put it in the page as a figure. */
static ema_status figure(FILE *fp, const char *dir, const char *name, const char *caption,
                         const char *cls, draw_fn draw, void *ctx, ema_error *err)
{
    char svg[PATH_CAP], png[PATH_CAP], f[300];
    snprintf(f, sizeof f, "%s.svg", name);
    ema_rp_join(svg, sizeof svg, dir, f);
    snprintf(f, sizeof f, "%s.png", name);
    ema_rp_join(png, sizeof png, dir, f);
    ema_status st = draw(svg, ctx, err);
    if (!st)
        st = draw(png, ctx, err);
    if (st)
        return st;
    fprintf(fp, "<figure class=\"%s\">", cls ? cls : "wide");
    if ((st = inline_svg(fp, svg, name, caption, err)))
        return st;
    fputs("<figcaption>", fp);
    esc(fp, caption);
    fprintf(fp, " <a href=\"%s.png\">PNG</a></figcaption></figure>\n", name);
    return EMA_OK;
}

/* ---------------------------------------------------------------------------------------------
 * The page.
 * ------------------------------------------------------------------------------------------- */

static const char *const CSS =
    "body{font-family:'DejaVu Sans',Arial,sans-serif;margin:0 auto;max-width:1180px;"
    "padding:0 24px 48px;color:#1a1a1a;background:#fff;line-height:1.4}"
    "h1{font-size:1.7em;margin:24px 0 4px}h2{font-size:1.3em;border-bottom:2px solid #1f5fa8;"
    "padding-bottom:3px;margin-top:36px}h3{font-size:1.05em;margin:18px 0 6px}"
    "table{border-collapse:collapse;margin:8px 0 12px;font-size:0.9em}"
    "th,td{border:1px solid #c8c8c8;padding:2px 8px;text-align:right;vertical-align:top}"
    "td{white-space:nowrap}td.l{white-space:normal}"
    "th{background:#eef3f9}td.l,th.l{text-align:left}tr.rej td{background:#fdeeee}"
    "td.bad{color:#b00020;font-weight:bold}"
    ".note{background:#fff6da;border-left:4px solid #e0a800;padding:6px 10px}"
    ".sub{color:#555;margin-top:0}nav a{margin-right:14px}"
    "figure{margin:10px 0;display:inline-block;vertical-align:top}"
    "figure.wide{display:block}figure.ring{width:32%;margin-right:1%}"
    "svg.plot{width:100%;height:auto;display:block}"
    "figcaption{font-size:0.85em;color:#444}dl{display:grid;grid-template-columns:max-content auto;"
    "gap:2px 16px}dt{font-weight:bold}dd{margin:0}";

static void fmt(char *b, size_t cap, const char *f, double v)
{
    if (isfinite(v))
        snprintf(b, cap, f, v);
    else
        snprintf(b, cap, "-");
}

static void td_num(FILE *fp, const char *f, double v)
{
    char b[64];
    fmt(b, sizeof b, f, v);
    fprintf(fp, "<td>%s</td>", b);
}

static ema_status sec_summary(FILE *fp, const ema_campaign *c, json_t *fr, const char *dir,
                              ema_error *err)
{
    fputs("<h2 id=\"summary\">Campaign</h2>\n<dl>", fp);
    fputs("<dt>Campaign</dt><dd>", fp);
    esc(fp, c->name);
    fputs(" (", fp);
    esc(fp, c->path);
    fputs(")</dd>", fp);
    size_t nt = 0, ns = 0, no = 0;
    for (size_t i = 0; i < c->n_points; i++) {
        if (strcmp(c->points[i].part, "tread") == 0)
            nt++;
        else if (strcmp(c->points[i].part, "sidewall") == 0)
            ns++;
        else
            no++;
    }
    fprintf(fp, "<dt>Points</dt><dd>%zu (%zu tread, %zu sidewall, %zu other)</dd>", c->n_points,
            nt, ns, no);
    fprintf(fp, "<dt>Channels</dt><dd>%zu (1 force, %zu responses)</dd>", c->n_channels,
            c->n_channels - 1);
    fprintf(fp, "<dt>Recordings</dt><dd>%zu</dd>", c->n_recordings);
    fprintf(fp, "<dt>FRF type</dt><dd>%s</dd>", ema_frf_type_name(c->frf_type));
    const char *estimator = json_string_value(json_object_get(fr, "estimator"));
    fprintf(fp, "<dt>Estimator</dt><dd>%s</dd>", estimator ? estimator : "-");
    static const char *const keys[][3] = {
        {"fs_hz", "Sample rate", "%.6g Hz"},        {"block_s", "Block length", "%.4f s"},
        {"df_hz", "Line spacing", "%.6g Hz"},       {"force_window_s", "Force window", "%.4f s"},
        {"exp_window_tau_s", "Exponential window time constant", "%.6g s"}};
    for (size_t k = 0; k < sizeof keys / sizeof keys[0]; k++) {
        char b[64];
        double v = json_number_value(json_object_get(fr, keys[k][0]));
        fmt(b, sizeof b, keys[k][2], v);
        if (k == 4 && v == 0)
            snprintf(b, sizeof b, "none (no exponential window)");
        fprintf(fp, "<dt>%s</dt><dd>%s</dd>", keys[k][1], b);
    }
    fputs("</dl>\n", fp);
    /* The hit table. */
    json_t *recs = json_object_get(fr, "recordings");
    if (!json_is_array(recs))
        return ema_fail(err, EMA_EFORMAT, "%s/frf-report.json: recordings: expected an array",
                        dir);
    fputs("<h3 id=\"hits\">Hits</h3>\n<table id=\"hit-table\"><tr><th class=\"l\">recording"
          "</th><th>excitation node</th><th>found</th><th>accepted</th><th>rejected</th><th>peak "
          "force (N)</th>", fp);
    size_t n_resp = 0;
    for (size_t i = 0; i < c->n_channels && n_resp < 16; i++) {
        if (i == c->force_index)
            continue;
        const ema_point *p = ema_campaign_point(c, c->channels[i].node);
        fputs("<th>min. coherence ", fp);
        if (p && p->label[0])
            esc(fp, p->label);
        else
            fprintf(fp, "%d", c->channels[i].node);
        fputs("</th>", fp);
        n_resp++;
    }
    fputs("<th class=\"l\">rejected hits</th></tr>\n", fp);
    size_t total = 0, acc = 0;
    for (size_t i = 0; i < json_array_size(recs); i++) {
        json_t *r = json_array_get(recs, i), *hits = json_object_get(r, "hits");
        json_t *coh = json_object_get(r, "min_coherence_resp");
        long long nf = json_integer_value(json_object_get(r, "n_found"));
        long long na = json_integer_value(json_object_get(r, "n_accepted"));
        total += (size_t)nf, acc += (size_t)na;
        fprintf(fp, "<tr%s><td class=\"l\">", na < nf ? " class=\"rej\"" : "");
        esc(fp, json_string_value(json_object_get(r, "file")));
        fprintf(fp, "</td><td>%lld</td><td>%lld</td><td>%lld</td><td>%lld</td>",
                json_integer_value(json_object_get(r, "excitation_node")), nf, na, nf - na);
        double lo = INFINITY, hi = 0;
        for (size_t h = 0; h < json_array_size(hits); h++) {
            double f = fabs(json_number_value(json_object_get(json_array_get(hits, h), "peak_n")));
            lo = f < lo ? f : lo;
            hi = f > hi ? f : hi;
        }
        if (hi > 0)
            fprintf(fp, "<td>%.0f &ndash; %.0f</td>", lo, hi);
        else
            fputs("<td>-</td>", fp);
        for (size_t j = 0; j < n_resp; j++)
            td_num(fp, "%.3f", json_number_value(json_array_get(coh, j)));
        fputs("<td class=\"l\">", fp);
        int first = 1;
        for (size_t h = 0; h < json_array_size(hits); h++) {
            json_t *o = json_array_get(hits, h);
            const char *v = json_string_value(json_object_get(o, "verdict"));
            const char *why = json_string_value(json_object_get(o, "reason"));
            if (v && strcmp(v, "accepted") == 0)
                continue;
            fprintf(fp, "%shit %zu at %.3f s: <b>", first ? "" : "<br>", h + 1,
                    json_number_value(json_object_get(o, "trigger_s")));
            esc(fp, v);
            fputs("</b>", fp);
            if (why && *why) {
                fputs(" (", fp);
                esc(fp, why);
                fputs(")", fp);
            }
            first = 0;
        }
        fputs(first ? "-</td></tr>\n" : "</td></tr>\n", fp);
    }
    fprintf(fp, "</table>\n<p>%zu hits found, %zu accepted, %zu rejected.</p>\n", total, acc,
            total - acc);
    return EMA_OK;
}

static const char *point_label(const ema_frf_set *s, int node)
{
    for (size_t i = 0; i < s->n_points; i++)
        if (s->points[i].node == node && s->points[i].label[0])
            return s->points[i].label;
    return NULL;
}

static const ema_point *set_point(const ema_frf_set *s, int node)
{
    for (size_t i = 0; i < s->n_points; i++)
        if (s->points[i].node == node)
            return &s->points[i];
    return NULL;
}

/* The FRFs shown: the driving point, the other responses at its reference (rim left out), then
 * the transfers to the references nearest 90 and 180 degrees away. */
static size_t choose_frfs(const ema_frf_set *s, int n_more, size_t *pick)
{
    size_t n = 0, dp = SIZE_MAX;
    for (size_t i = 0; i < s->n_frf && dp == SIZE_MAX; i++)
        if (s->resp_node[i] == s->ref_node[i] && s->resp_dir[i] == s->ref_dir[i])
            dp = i;
    if (dp == SIZE_MAX)
        dp = 0;
    pick[n++] = dp;
    int want = n_more;
    for (size_t i = 0; i < s->n_frf && want > 0; i++) {
        const ema_point *p = set_point(s, s->resp_node[i]);
        if (i != dp && s->ref_node[i] == s->ref_node[dp] && (!p || strcmp(p->part, "rim") != 0))
            pick[n++] = i, want--;
    }
    const ema_point *p0 = set_point(s, s->ref_node[dp]);
    static const double away[] = {180, 90, 45, 135};
    for (size_t a = 0; a < 4 && want > 0 && p0 && isfinite(p0->angle_deg); a++) {
        size_t best = SIZE_MAX;
        double bd = 1e9;
        for (size_t i = 0; i < s->n_frf; i++) {
            const ema_point *p = set_point(s, s->ref_node[i]);
            if (s->resp_node[i] != s->resp_node[dp] || !p || !isfinite(p->angle_deg))
                continue;
            double dd = fabs(fmod(fabs(p->angle_deg - p0->angle_deg), 360) - away[a]);
            int taken = 0;
            for (size_t k = 0; k < n; k++)
                taken |= pick[k] == i;
            if (!taken && dd < bd)
                bd = dd, best = i;
        }
        if (best != SIZE_MAX && bd < 30)
            pick[n++] = best, want--;
    }
    return n;
}

static const char *frf_unit(ema_frf_type t)
{
    return t == EMA_FRF_ACCELERANCE ? "(m/s^2)/N" : t == EMA_FRF_MOBILITY ? "(m/s)/N" : "m/N";
}

static ema_status sec_frf(FILE *fp, const char *dir, const ema_frf_set *meas,
                          const ema_frf_set *syn, const csv *serr, ema_error *err)
{
    fputs("<h2 id=\"frf\">Frequency response functions</h2>\n", fp);
    if (!syn)
        note_box(fp, "No synthesised FRFs (synthesis stage skipped): measured FRFs only.");
    if (serr) {
        int ce = ema_rp_csv_col(serr, "error_pct"), cf = ema_rp_csv_col(serr, "frac");
        double worst = 0, sum = 0;
        for (size_t i = 0; i < serr->n_rows && ce >= 0; i++) {
            double e = ema_rp_cell_num(serr->rows[i][ce]);
            sum += e;
            if (e > worst)
                worst = e;
        }
        (void)cf;
        fprintf(fp, "<p>Synthesis error over the modal band (synth-errors.csv): worst %.2f %%, "
                "mean %.2f %% over %zu FRFs.</p>\n", worst,
                serr->n_rows ? sum / (double)serr->n_rows : 0.0, serr->n_rows);
    }
    size_t pick[16];
    size_t n = choose_frfs(meas, 3, pick);
    for (size_t k = 0; k < n; k++) {
        size_t i = pick[k];
        frf_plot c = {meas, syn, i, frf_unit(meas->type), ""};
        const char *lr = point_label(meas, meas->resp_node[i]);
        const char *lf = point_label(meas, meas->ref_node[i]);
        snprintf(c.title, sizeof c.title, "%s: response %d%s%s%s, excitation %d%s%s%s%s",
                 k == 0 ? "Driving point" : "Transfer", meas->resp_node[i], lr ? " (" : "",
                 lr ? lr : "", lr ? ")" : "", meas->ref_node[i], lf ? " (" : "", lf ? lf : "",
                 lf ? ")" : "", "");
        char name[64], cap[400];
        snprintf(name, sizeof name, "frf-%d-%d", meas->resp_node[i], meas->ref_node[i]);
        char ebuf[96] = "";
        if (serr && i < serr->n_rows && ema_rp_csv_col(serr, "error_pct") >= 0)
            snprintf(ebuf, sizeof ebuf, "; synthesis error %s %%, FRAC %s",
                     serr->rows[i][ema_rp_csv_col(serr, "error_pct")],
                     ema_rp_csv_col(serr, "frac") >= 0 ? serr->rows[i][ema_rp_csv_col(serr, "frac")] : "-");
        snprintf(cap, sizeof cap, "%s (%s, FRF.uff%s): magnitude and phase, measured (solid) "
                 "and synthesised (dashed), coherence below%s.", c.title,
                 ema_frf_type_name(meas->type), syn ? ", synth.uff" : "", ebuf);
        ema_status st = figure(fp, dir, name, cap, "wide", ema_rp_draw_frf, &c, err);
        if (st)
            return st;
    }
    return EMA_OK;
}

static void mode_title(char *b, size_t cap, const ema_mode *m)
{
    if (m->family[0] && m->n >= 0)
        snprintf(b, cap, "Mode %d: %.2f Hz, %s n = %d", m->index, m->frequency_hz, m->family,
                 m->n);
    else
        snprintf(b, cap, "Mode %d: %.2f Hz", m->index, m->frequency_hz);
}

static ema_status sec_modes(FILE *fp, const char *dir, const ema_mode_set *ms, double R,
                            ema_error *err)
{
    fputs("<h2 id=\"modes\">Modes</h2>\n", fp);
    fprintf(fp, "<p>%zu modes identified by %s in %.6g to %.6g Hz (modes.json), shapes over %zu "
            "DOFs, scaling %s. Family and wavenumber n from the shape: tread harmonic and "
            "sidewall phase.</p>\n", ms->n_modes, ms->method, ms->band_hz[0], ms->band_hz[1],
            ms->n_dof, ms->scaling[0] ? ms->scaling : "-");
    fputs("<table id=\"mode-table\"><tr><th>mode</th><th>frequency (Hz)</th><th>damping "
          "(%)</th><th>MPC (-)</th><th>MPD (deg)</th><th class=\"l\">family</th><th>n</th>"
          "</tr>\n", fp);
    for (size_t k = 0; k < ms->n_modes; k++) {
        const ema_mode *m = &ms->modes[k];
        fprintf(fp, "<tr class=\"mode\"><td>%d</td>", m->index);
        td_num(fp, "%.3f", m->frequency_hz);
        td_num(fp, "%.3f", 100 * m->damping_ratio);
        td_num(fp, "%.3f", m->mpc);
        td_num(fp, "%.1f", m->mpd_deg);
        fputs("<td class=\"l\">", fp);
        esc(fp, m->family[0] ? m->family : "-");
        if (m->n >= 0)
            fprintf(fp, "</td><td>%d</td></tr>\n", m->n);
        else
            fputs("</td><td>-</td></tr>\n", fp);
    }
    fputs("</table>\n<h3 id=\"shapes\">Mode shapes</h3>\n", fp);
    size_t n_tread = 0;
    for (size_t j = 0; j < ms->n_dof; j++) {
        const ema_point *p = ema_mode_set_point(ms, ms->dof_node[j]);
        n_tread += p && strcmp(p->part, "tread") == 0 && isfinite(p->angle_deg) &&
                   (ms->dof_dir[j] == EMA_DIR_RADIAL || ms->dof_dir[j] == -EMA_DIR_RADIAL);
    }
    if (n_tread < 3) {
        note_box(fp, "The shapes are not drawn as rings: fewer than 3 radial tread DOFs with "
                     "angles (part \"tread\" in the campaign's points).");
        return EMA_OK;
    }
    fprintf(fp, "<p>Radial shape at the measured angles drawn over the undeformed tread ring "
            "(radius %.3f m) and a schematic sidewall ring; the largest displacement is scaled "
            "to 22 %% of the radius; the rim (inner circle) is fixed.</p>\n<div>", R);
    for (size_t k = 0; k < ms->n_modes; k++) {
        ring_plot c = {ms, k, R, ""};
        mode_title(c.title, sizeof c.title, &ms->modes[k]);
        char name[32], cap[256], d[32], m[32];
        snprintf(name, sizeof name, "mode-%02zu", k + 1);
        fmt(d, sizeof d, "%.2f", 100 * ms->modes[k].damping_ratio);
        fmt(m, sizeof m, "%.3f", ms->modes[k].mpc);
        snprintf(cap, sizeof cap, "%s; damping %s %%, MPC %s.", c.title, d, m);
        ema_status st = figure(fp, dir, name, cap, "ring", ema_rp_draw_ring, &c, err);
        if (st)
            return st;
    }
    fputs("</div>\n", fp);
    return EMA_OK;
}

static ema_status sec_mac(FILE *fp, const char *dir, ema_error *err)
{
    char path[PATH_CAP];
    ema_status st;
    fputs("<h2 id=\"mac\">MAC</h2>\n", fp);
    csv *t = NULL;
    ema_rp_join(path, sizeof path, dir, "mac.csv");
    if (ema_rp_file_exists(dir, "mac.csv")) {
        if ((st = ema_rp_csv_read(path, &t, err)))
            return st;
        heat_plot h = {t, "AutoMAC of the identified modes", "Mode (Hz)", "Mode", 0, NULL};
        st = figure(fp, dir, "mac", "AutoMAC of the identified modes (mac.csv): off-diagonal "
                    "values near 0 mean distinct shapes on the measured DOFs.", "wide", ema_rp_draw_heat,
                    &h, err);
        ema_rp_csv_free(t);
        if (st)
            return st;
    } else {
        note_box(fp, "AutoMAC not available (mac stage skipped).");
    }
    if (!ema_rp_file_exists(dir, "mac-model.csv")) {
        note_box(fp, "Model against test MAC not available: no fitted tire model.");
        return EMA_OK;
    }
    csv *pt = NULL;
    ema_rp_join(path, sizeof path, dir, "mac-model-pairs.csv");
    if (!ema_rp_file_exists(dir, "mac-model-pairs.csv"))
        return ema_fail(err, EMA_EIO, "%s: missing (mac-model.csv is there)", path);
    if ((st = ema_rp_csv_read(path, &pt, err)))
        return st;
    ema_rp_join(path, sizeof path, dir, "mac-model.csv");
    if ((st = ema_rp_csv_read(path, &t, err))) {
        ema_rp_csv_free(pt);
        return st;
    }
    int c[6] = {ema_rp_csv_col(pt, "index_a"), ema_rp_csv_col(pt, "f_a_hz"), ema_rp_csv_col(pt, "index_b"),
                ema_rp_csv_col(pt, "f_b_hz"), ema_rp_csv_col(pt, "df_pct"), ema_rp_csv_col(pt, "mac")};
    int cb = ema_rp_csv_col(pt, "below_threshold");
    for (int k = 0; k < 6; k++)
        if (c[k] < 0) {
            ema_rp_csv_free(t);
            ema_rp_csv_free(pt);
            return ema_fail(err, EMA_EFORMAT, "%s/mac-model-pairs.csv: unexpected columns", dir);
        }
    /* The heatmap shows the model modes paired with test modes, in the order of the pairs. */
    size_t *cols = ema_calloc(pt->n_rows + 1, sizeof *cols), nsel = 0;
    if (!cols) {
        ema_rp_csv_free(t);
        ema_rp_csv_free(pt);
        return ema_fail(err, EMA_ENOMEM, "out of memory");
    }
    for (size_t i = 0; i < pt->n_rows; i++) {
        double b = ema_rp_cell_num(pt->rows[i][c[2]]);
        if (b >= 1 && b <= (double)(t->n_cols - 1))
            cols[nsel++] = (size_t)b - 1;
    }
    heat_plot h = {t, "MAC: test modes (rows) against their paired model modes (columns)",
                   "Paired model mode (Hz)", "Test mode", nsel, cols};
    char cap[300];
    snprintf(cap, sizeof cap, "MAC of the identified modes against the fitted tire model's "
             "modes (mac-model.csv: %zu model modes in the band); the columns are the model "
             "modes of the one-to-one pairing (mac-model-pairs.csv).", t->n_cols - 1);
    st = figure(fp, dir, "mac-model", cap, "wide", ema_rp_draw_heat, &h, err);
    free(cols);
    ema_rp_csv_free(t);
    t = pt;
    if (st) {
        ema_rp_csv_free(t);
        return st;
    }
    fputs("<h3>Pairs (one-to-one, maximum total MAC)</h3>\n<table id=\"mac-pairs\"><tr><th>test "
          "mode</th><th>test (Hz)</th><th>model mode</th><th>model (Hz)</th><th>difference "
          "(%)</th><th>MAC (-)</th></tr>\n", fp);
    for (size_t i = 0; i < t->n_rows; i++) {
        char **r = t->rows[i];
        int low = cb >= 0 && strcmp(r[cb], "1") == 0;
        fprintf(fp, "<tr class=\"pair\"><td>%s</td>", r[c[0]]);
        td_num(fp, "%.3f", ema_rp_cell_num(r[c[1]]));
        fprintf(fp, "<td>%s</td>", r[c[2]]);
        td_num(fp, "%.3f", ema_rp_cell_num(r[c[3]]));
        td_num(fp, "%+.2f", ema_rp_cell_num(r[c[4]]));
        char b[32];
        fmt(b, sizeof b, "%.3f", ema_rp_cell_num(r[c[5]]));
        fprintf(fp, "<td%s>%s</td></tr>\n", low ? " class=\"bad\"" : "", b);
    }
    fputs("</table>\n", fp);
    ema_rp_csv_free(t);
    return EMA_OK;
}

static ema_status sec_tire(FILE *fp, const char *dir, ema_error *err)
{
    fputs("<h2 id=\"tire\">Tire model against the test</h2>\n", fp);
    if (!ema_rp_file_exists(dir, "tire-fit.csv") || !ema_rp_file_exists(dir, "tire-model.csv")) {
        note_box(fp, "Tire model fit not available (stage skipped, see the run log).");
        return EMA_OK;
    }
    char path[PATH_CAP];
    csv *f = NULL, *m = NULL, *p = NULL;
    ema_status st;
    ema_rp_join(path, sizeof path, dir, "tire-fit.csv");
    if ((st = ema_rp_csv_read(path, &f, err)))
        return st;
    ema_rp_join(path, sizeof path, dir, "tire-model.csv");
    if ((st = ema_rp_csv_read(path, &m, err)))
        goto done;
    tire_plot tp = {f, m};
    if ((st = figure(fp, dir, "tire-model", "Natural frequency against wavenumber: measured "
                     "modes (markers, tire-fit.csv) and the fitted model's two branches "
                     "(lines, tire-model.csv).", "wide", ema_rp_draw_tire, &tp, err)))
        goto done;
    ema_rp_join(path, sizeof path, dir, "tire-fit-params.csv");
    if (ema_rp_file_exists(dir, "tire-fit-params.csv")) {
        if ((st = ema_rp_csv_read(path, &p, err)))
            goto done;
        fputs("<h3>Identified parameters (tire-params.json)</h3>\n<table><tr><th class=\"l\">"
              "parameter</th><th class=\"l\">unit</th><th>value</th><th>standard error</th>"
              "<th>relative (%)</th></tr>\n", fp);
        for (size_t i = 0; i < p->n_rows; i++) {
            fputs("<tr><td class=\"l\">", fp);
            esc(fp, p->rows[i][0]);
            fputs("</td><td class=\"l\">", fp);
            esc(fp, p->n_cols > 1 ? p->rows[i][1] : "");
            fputs("</td>", fp);
            for (size_t j = 2; j < 5 && j < p->n_cols; j++) {
                const char *v = p->rows[i][j];
                fputs("<td>", fp);
                esc(fp, !v[0] ? "" : isfinite(ema_rp_cell_num(v)) ? v : "-");
                fputs("</td>", fp);
            }
            fputs("</tr>\n", fp);
        }
        fputs("</table>\n", fp);
    }
    static const char *const cols[] = {"order", "family", "n", "measured_hz", "predicted_hz",
                                       "predicted_std_hz", "error_pct", "fitted"};
    int c[8];
    for (int k = 0; k < 8; k++)
        if ((c[k] = ema_rp_csv_col(f, cols[k])) < 0) {
            st = ema_fail(err, EMA_EFORMAT, "%s/tire-fit.csv: missing column %s", dir, cols[k]);
            goto done;
        }
    fputs("<h3>Measured and predicted frequencies (tire-fit.csv)</h3>\n<table id=\"tire-table\">"
          "<tr><th>mode</th><th class=\"l\">family</th><th>n</th><th>measured (Hz)</th>"
          "<th>model (Hz)</th><th>model std (Hz)</th><th>error (%)</th><th class=\"l\">fitted"
          "</th></tr>\n", fp);
    for (size_t i = 0; i < f->n_rows; i++) {
        char **r = f->rows[i];
        double e = ema_rp_cell_num(r[c[6]]);
        fprintf(fp, "<tr><td>%s</td><td class=\"l\">", r[c[0]]);
        esc(fp, r[c[1]]);
        fprintf(fp, "</td><td>%s</td>", r[c[2]]);
        td_num(fp, "%.3f", ema_rp_cell_num(r[c[3]]));
        td_num(fp, "%.3f", ema_rp_cell_num(r[c[4]]));
        td_num(fp, "%.3f", ema_rp_cell_num(r[c[5]]));
        char b[32];
        fmt(b, sizeof b, "%+.2f", e);
        fprintf(fp, "<td%s>%s</td><td class=\"l\">%s</td></tr>\n",
                fabs(e) > 5 ? " class=\"bad\"" : "", b, strcmp(r[c[7]], "1") == 0 ? "yes" : "");
    }
    fputs("</table>\n<p>Errors beyond &plusmn;5 % are in red.</p>\n", fp);
done:
    ema_rp_csv_free(f);
    ema_rp_csv_free(m);
    ema_rp_csv_free(p);
    return st;
}

static void json_num_td(FILE *fp, json_t *o, const char *key, const char *f)
{
    json_t *v = json_object_get(o, key);
    td_num(fp, f, json_is_number(v) ? json_number_value(v) : NAN);
}

/* The fit figures of a diagnosis candidate (or the baseline) as the rest of a table row. */
static void fit_cells(FILE *fp, json_t *o)
{
    json_num_td(fp, o, "n_params", "%.0f");
    json_num_td(fp, o, "rms_error_pct", "%.4g");
    json_num_td(fp, o, "max_error_pct", "%.4g");
    json_num_td(fp, o, "aicc", "%.4g");
    json_num_td(fp, o, "bic", "%.4g");
    json_num_td(fp, o, "cv_rms_error_pct", "%.4g");
    fputs("</tr>\n", fp);
}

/* The damping laws of diagnosis.json ("damping": docs/formats.md): the one named, each law's
 * fit in percentage points with its parameters and standard errors, the ratios per mode. */
static void diag_damping(FILE *fp, json_t *root)
{
    json_t *d = json_object_get(root, "damping");
    if (!json_is_object(d))
        return;
    fputs("<h3 id=\"diag-damping-title\">Damping</h3>\n", fp);
    const char *best = json_string_value(json_object_get(d, "best"));
    const char *ev = json_string_value(json_object_get(d, "evidence"));
    if (!best) {
        note_box(fp, ev ? ev : "No damping law fitted.");
        return;
    }
    fputs("<p>Best damping law: <b id=\"diag-damping-best\">", fp);
    esc(fp, best);
    fputs("</b></p>\n<table id=\"diag-damping\"><tr><th class=\"l\">law</th><th>parameters</th>"
          "<th>RMS error (points)</th><th>max error (points)</th><th>AICc</th><th>BIC</th>"
          "<th>CV RMS error (points)</th><th class=\"l\">values (standard error)</th></tr>\n", fp);
    json_t *cands = json_object_get(d, "candidates");
    for (size_t i = 0; i < json_array_size(cands); i++) {
        json_t *o = json_array_get(cands, i);
        fputs("<tr><td class=\"l\">", fp);
        esc(fp, json_string_value(json_object_get(o, "name")));
        fputs("</td>", fp);
        json_num_td(fp, o, "n_params", "%.0f");
        json_num_td(fp, o, "rms_error_pts", "%.3f");
        json_num_td(fp, o, "max_error_pts", "%.3f");
        json_num_td(fp, o, "aicc", "%.1f");
        json_num_td(fp, o, "bic", "%.1f");
        json_num_td(fp, o, "cv_rms_error_pts", "%.3f");
        fputs("<td class=\"l\">", fp);
        const char *key;
        json_t *v;
        int first = 1;
        json_object_foreach(json_object_get(o, "params"), key, v) {
            json_t *val = json_object_get(v, "value"), *se = json_object_get(v, "std_error");
            fputs(first ? "" : ", ", fp);
            first = 0;
            esc(fp, key);
            if (json_is_true(json_object_get(v, "at_bound"))) {
                fputs(" = 0 (at its bound)", fp);
                continue;
            }
            char b[64], e[64];
            fmt(b, sizeof b, "%.4g", json_is_number(val) ? json_number_value(val) : NAN);
            fmt(e, sizeof e, "%.2g", json_is_number(se) ? json_number_value(se) : NAN);
            fprintf(fp, " = %s (%s)", b, e);
        }
        fputs("</td></tr>\n", fp);
    }
    fputs("</table>\n", fp);
    if (ev) {
        fputs("<p class=\"evidence\">", fp);
        esc(fp, ev);
        fputs("</p>\n", fp);
    }
    json_t *modes = json_object_get(d, "modes");
    if (json_array_size(modes) == 0)
        return;
    fputs("<table id=\"diag-damping-modes\"><tr><th>mode</th><th class=\"l\">family</th><th>n</th>"
          "<th>frequency (Hz)</th><th>measured (%)</th><th>rayleigh (%)</th>", fp);
    int other = strcmp(best, "rayleigh") != 0;
    if (other) {
        fputs("<th>", fp);
        esc(fp, best);
        fputs(" (%)</th>", fp);
    }
    fputs("</tr>\n", fp);
    for (size_t i = 0; i < json_array_size(modes); i++) {
        json_t *o = json_array_get(modes, i);
        fputs("<tr>", fp);
        json_num_td(fp, o, "order", "%.0f");
        fputs("<td class=\"l\">", fp);
        esc(fp, json_string_value(json_object_get(o, "family")));
        fputs("</td>", fp);
        json_num_td(fp, o, "n", "%.0f");
        json_num_td(fp, o, "frequency_hz", "%.3f");
        json_num_td(fp, o, "measured_pct", "%.2f");
        json_num_td(fp, o, "rayleigh_pct", "%.2f");
        if (other)
            json_num_td(fp, o, "best_pct", "%.2f");
        fputs("</tr>\n", fp);
    }
    fputs("</table>\n", fp);
}

static ema_status sec_diagnosis(FILE *fp, const char *dir, ema_error *err)
{
    fputs("<h2 id=\"diagnosis\">Diagnosis</h2>\n", fp);
    if (!ema_rp_file_exists(dir, "diagnosis.json")) {
        note_box(fp, "Diagnosis not available: the diagnose stage is not part of this build or "
                     "was skipped (see the run log).");
        return EMA_OK;
    }
    char path[PATH_CAP];
    ema_rp_join(path, sizeof path, dir, "diagnosis.json");
    json_t *root = NULL;
    ema_status st = ema_json_load(path, &root, err);
    if (st)
        return st;
    const char *best = json_string_value(json_object_get(root, "best"));
    fputs("<p>Best explanation: <b id=\"diag-best\">", fp);
    esc(fp, best ? best : "-");
    fputs("</b></p>\n", fp);
    json_t *gain = json_object_get(root, "gain"), *base = json_object_get(root, "baseline");
    fputs("<table id=\"diag-gain\"><tr><th class=\"l\">gain</th><th>RMS error ratio (-)</th>"
          "<th>max error before (%)</th><th>max error after (%)</th><th>&Delta;AICc (-)</th>"
          "</tr>\n<tr><td class=\"l\">", fp);
    esc(fp, best ? best : "-");
    fputs("</td>", fp);
    json_num_td(fp, gain, "rms_error_ratio", "%.4g");
    json_num_td(fp, gain, "max_error_pct_before", "%.4g");
    json_num_td(fp, gain, "max_error_pct_after", "%.4g");
    json_num_td(fp, gain, "delta_aicc", "%.4g");
    fputs("</tr></table>\n", fp);
    json_t *cands = json_object_get(root, "candidates");
    fputs("<table id=\"diag-candidates\"><tr><th class=\"l\">model</th><th>parameters</th>"
          "<th>RMS error (%)</th><th>max error (%)</th><th>AICc</th><th>BIC</th><th>CV RMS "
          "error (%)</th></tr>\n", fp);
    int base_listed = 0;
    for (size_t i = 0; i < json_array_size(cands); i++) {
        const char *nm = json_string_value(json_object_get(json_array_get(cands, i), "name"));
        base_listed |= nm && strcmp(nm, "baseline") == 0;
    }
    if (base && !base_listed) {
        fputs("<tr><td class=\"l\">baseline</td>", fp);
        fit_cells(fp, base);
    }
    for (size_t i = 0; i < json_array_size(cands); i++) {
        json_t *o = json_array_get(cands, i);
        fputs("<tr><td class=\"l\">", fp);
        esc(fp, json_string_value(json_object_get(o, "name")));
        fputs("</td>", fp);
        fit_cells(fp, o);
    }
    fputs("</table>\n", fp);
    json_t *nn = json_object_get(root, "best_extension_not_named");
    json_t *thr = json_object_get(root, "decision_threshold");
    if (json_is_object(nn) && json_is_string(json_object_get(nn, "name"))) {
        fputs("<p>Best extension, not named (below the decision threshold", fp);
        if (json_is_object(thr))
            fprintf(fp, ": &Delta;AICc &le; %g and cross-validated error ratio &ge; %g",
                    json_number_value(json_object_get(thr, "delta_aicc_max")),
                    json_number_value(json_object_get(thr, "cv_ratio_min")));
        fputs("): ", fp);
        esc(fp, json_string_value(json_object_get(nn, "name")));
        fprintf(fp, ", RMS error ratio %.4g, &Delta;AICc %.4g.</p>\n",
                json_number_value(json_object_get(nn, "rms_error_ratio")),
                json_number_value(json_object_get(nn, "delta_aicc")));
    }
    const char *ev = json_string_value(json_object_get(root, "evidence"));
    if (ev) {
        fputs("<p class=\"evidence\">", fp);
        esc(fp, ev);
        fputs("</p>\n", fp);
    }
    json_t *modes = json_object_get(root, "modes");
    if (json_array_size(modes) > 0) {
        diag_plot dp = {modes};
        if ((st = figure(fp, dir, "diagnosis", "Error of each measured mode: the paper's model "
                         "(baseline) and the best extension (diagnosis.json).", "wide",
                         ema_rp_draw_diag, &dp, err))) {
            json_decref(root);
            return st;
        }
        fputs("<table id=\"diag-modes\"><tr><th>mode</th><th class=\"l\">family</th><th>n</th>"
              "<th>measured (Hz)</th><th>baseline (Hz)</th><th>error (%)</th><th class=\"l\">"
              "extension</th><th>extension (Hz)</th><th>error (%)</th></tr>\n", fp);
        for (size_t i = 0; i < json_array_size(modes); i++) {
            json_t *o = json_array_get(modes, i);
            fputs("<tr>", fp);
            json_num_td(fp, o, "order", "%.0f");
            fputs("<td class=\"l\">", fp);
            esc(fp, json_string_value(json_object_get(o, "family")));
            fputs("</td>", fp);
            json_num_td(fp, o, "n", "%.0f");
            json_num_td(fp, o, "measured_hz", "%.3f");
            json_num_td(fp, o, "baseline_hz", "%.3f");
            json_num_td(fp, o, "baseline_error_pct", "%+.2f");
            fputs("<td class=\"l\">", fp);
            esc(fp, json_string_value(json_object_get(o, "extension")));
            fputs("</td>", fp);
            json_num_td(fp, o, "extension_hz", "%.3f");
            json_num_td(fp, o, "extension_error_pct", "%+.2f");
            fputs("</tr>\n", fp);
        }
        fputs("</table>\n", fp);
    }
    diag_damping(fp, root);
    json_decref(root);
    return EMA_OK;
}

static void sec_log(FILE *fp, const ema_report_log *log)
{
    fputs("<h2 id=\"log\">Run log</h2>\n<table><tr><th class=\"l\">stage</th><th class=\"l\">"
          "state</th><th>time (s)</th><th class=\"l\">files</th><th class=\"l\">note</th></tr>\n",
          fp);
    for (size_t i = 0; log && i < log->n_stages; i++) {
        const ema_report_stage *s = &log->stages[i];
        fputs("<tr><td class=\"l\">", fp);
        esc(fp, s->name);
        fprintf(fp, "</td><td class=\"l\">%s</td><td>%.3f</td><td class=\"l\">",
                s->done ? "done" : "<b>skipped</b>", s->seconds);
        esc(fp, s->files);
        fputs("</td><td class=\"l\">", fp);
        esc(fp, s->note);
        fputs("</td></tr>\n", fp);
    }
    fputs("</table>\n", fp);
}

ema_status ema_report_write(const char *dir, const char *campaign_path,
                            const ema_report_log *log, ema_error *err)
{
    if (!ema_plot_available())
        return ema_fail(err, EMA_EINVAL, "report: built without PLplot");
    char path[PATH_CAP];
    ema_campaign *camp = NULL;
    json_t *fr = NULL;
    ema_frf_set *meas = NULL, *syn = NULL;
    ema_mode_set *ms = NULL;
    csv *stab = NULL, *serr = NULL;
    ema_outfile of;
    int open = 0;
    ema_status st;
    if ((st = ema_campaign_read(campaign_path, &camp, err)))
        goto done;
    ema_rp_join(path, sizeof path, dir, "frf-report.json");
    if ((st = ema_json_load(path, &fr, err)))
        goto done;
    ema_rp_join(path, sizeof path, dir, "FRF.uff");
    if ((st = ema_uff_read_frf_set(path, &meas, err)) ||
        (st = ema_frf_set_set_points(meas, camp->points, camp->n_points, err)))
        goto done;
    if (ema_rp_file_exists(dir, "synth.uff")) {
        ema_rp_join(path, sizeof path, dir, "synth.uff");
        if ((st = ema_uff_read_frf_set(path, &syn, err)))
            goto done;
        if (syn->n_frf != meas->n_frf || syn->n_freq != meas->n_freq) {
            st = ema_fail(err, EMA_EDIM, "%s: %zu FRFs of %zu lines, FRF.uff has %zu of %zu",
                          path, syn->n_frf, syn->n_freq, meas->n_frf, meas->n_freq);
            goto done;
        }
    }
    if (ema_rp_file_exists(dir, "synth-errors.csv")) {
        ema_rp_join(path, sizeof path, dir, "synth-errors.csv");
        if ((st = ema_rp_csv_read(path, &serr, err)))
            goto done;
    }
    ema_rp_join(path, sizeof path, dir, "modes.json");
    if ((st = ema_modes_read(path, &ms, err)))
        goto done;
    ema_rp_join(path, sizeof path, dir, "stabilization.csv");
    if ((st = ema_rp_csv_read(path, &stab, err)))
        goto done;
    double R;
    ema_tire_params tp;
    ema_tire_params_default(&tp);
    ema_rp_join(path, sizeof path, dir, "tire-params.json");
    if (ema_rp_file_exists(dir, "tire-params.json") && (st = ema_tire_params_read(path, &tp, err)))
        goto done;
    R = tp.belt_radius_m;

    ema_rp_join(path, sizeof path, dir, "index.html");
    if ((st = ema_outfile_open(&of, path, err)))
        goto done;
    open = 1;
    FILE *fp = of.fp;
    fputs("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>", fp);
    esc(fp, camp->name);
    fprintf(fp, " - modal test report</title>\n<style>%s</style></head><body>\n<h1>", CSS);
    esc(fp, camp->name);
    fprintf(fp, "</h1>\n<p class=\"sub\">Modal test report written by ema %s from the stage "
            "files in this folder.</p>\n", ema_version());
    fputs("<nav><a href=\"#summary\">Campaign</a><a href=\"#frf\">FRFs</a><a href=\"#stab\">"
          "Stabilization</a><a href=\"#modes\">Modes</a><a href=\"#shapes\">Shapes</a><a href="
          "\"#mac\">MAC</a><a href=\"#tire\">Tire model</a><a href=\"#diagnosis\">Diagnosis</a>"
          "<a href=\"#log\">Run log</a></nav>\n", fp);
    for (size_t i = 0; log && i < log->n_stages; i++)
        if (!log->stages[i].done) {
            char b[600];
            snprintf(b, sizeof b, "Stage %s skipped: %s", log->stages[i].name,
                     log->stages[i].note);
            note_box(fp, b);
        }
    if ((st = sec_summary(fp, camp, fr, dir, err)) ||
        (st = sec_frf(fp, dir, meas, syn, serr, err)))
        goto done;
    fputs("<h2 id=\"stab\">Stabilization diagram</h2>\n", fp);
    for (size_t i = 0; log && i < log->n_stages; i++)
        if (strcmp(log->stages[i].name, "modes") == 0 && log->stages[i].note[0]) {
            fputs("<p>Identification: ", fp);
            esc(fp, log->stages[i].note);
            fputs(".</p>\n", fp);
        }
    stab_plot sp = {stab, meas, ms};
    if ((st = figure(fp, dir, "stabilization", "Poles of every model order by class "
                     "(stabilization.csv) over the sum of |H| of all FRFs; vertical dashed "
                     "lines: the selected modes (modes.json).", "wide", ema_rp_draw_stab, &sp, err)) ||
        (st = sec_modes(fp, dir, ms, R, err)) || (st = sec_mac(fp, dir, err)) ||
        (st = sec_tire(fp, dir, err)) || (st = sec_diagnosis(fp, dir, err)))
        goto done;
    sec_log(fp, log);
    fputs("</body></html>\n", fp);
    open = 0;
    st = ema_outfile_commit(&of, err);
done:
    if (open)
        ema_outfile_abort(&of);
    ema_rp_csv_free(stab);
    ema_rp_csv_free(serr);
    ema_mode_set_free(ms);
    ema_frf_set_free(meas);
    ema_frf_set_free(syn);
    json_decref(fr);
    ema_campaign_free(camp);
    return st;
}
