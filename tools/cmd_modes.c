/* ema modes: modal parameters from an FRF set (screening of dead FRFs, identification per
 * circumferential wavenumber or on the whole set, stabilization, automatic or manual selection,
 * LSFD shapes, uncertainty per mode) written as ema-modes-1. */
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>

#include "cli.h"
#include "ema/campaign.h"
#include "ema/plot.h"
#include "ema/uff.h"
#include "ema/wavenumber.h"

#define CMD "modes"
#define MAX_SELECT 256

static void usage(FILE *out)
{
    fprintf(out,
            "Usage: ema modes FRF.uff -o MODES.json [OPTIONS]\n"
            "Identify natural frequencies, damping ratios and mode shapes from FRFs.\n\n"
            "  -o, --output FILE     ema-modes-1 JSON output (\"-\" = stdout), required\n"
            "      --method NAME     lsce or plscf (default: plscf per wavenumber, lsce on the\n"
            "                        whole set)\n"
            "      --band LO:HI      analysis band, Hz (default: the whole FRF axis)\n"
            "      --order-max P     highest model order (default 60; plscf: the denominator\n"
            "                        degree, m P poles; default ceil(120/m) in 12..60)\n"
            "      --order-min P     lowest model order (default 2)\n"
            "      --select F1,F2..  use the poles nearest these frequencies (Hz) instead of the\n"
            "                        automatic selection\n"
            "      --stab FILE       stabilization diagram over the summed |H|, .svg or .png\n"
            "      --stab-csv FILE   stabilization diagram data: order,frequency_hz,damping_ratio,\n"
            "                        class,mac_prev (--wavenumber: also wavenumber,pattern)\n"
            "      --uff55 FILE      also write the modes as UFF datasets 55\n"
            "      --campaign FILE   take the point geometry from an ema-campaign-1 file; when one\n"
            "                        side of the FRF grid is a ring of uniformly spaced points,\n"
            "                        the modes are identified per circumferential wavenumber\n"
            "      --no-residuals    fit no lower/upper residuals in LSFD\n"
            "      --dimension SIDE  plscf: matrix dimension m of a responses x references grid,\n"
            "                        larger (default), smaller or references\n"
            "      --weight W        plscf: unit (default) or coherence (1/variance)\n"
            "      --clear-diagram   plscf: basis exp(-i w dt) with A_p = I: computational poles\n"
            "                        unstable (a clear diagram), poles less accurate\n"
            "      --wavenumber      identify per circumferential wavenumber (harmonics cos/sin(n\n"
            "                        theta) over the ring of --campaign); an error without a ring\n"
            "      --no-wavenumber   identify on the whole set even over a ring\n"
            "      --no-screen       use every FRF (by default FRFs that are zero, constant or at\n"
            "                        the noise floor are named on stderr and left out)\n"
            "      --timing          after the run, the wall and CPU seconds of each stage on\n"
            "                        stderr (reading, screening, impulse responses, QR, poles,\n"
            "                        mode vectors, stabilization, LSFD, writing, total)\n"
            "  -q, --quiet           no progress\n"
            "  -h, --help            this text\n");
}

static ema_status draw_stab(const char *path, const ema_stab_diagram *d, const ema_frf_set *s,
                            ema_error *err)
{
    size_t n = s->n_freq, np = d->n_poles;
    double *fx = calloc(n, sizeof *fx), *mif = calloc(n, sizeof *mif);
    double *px = calloc(np ? np : 1, sizeof *px), *py = calloc(np ? np : 1, sizeof *py);
    if (!fx || !mif || !px || !py) {
        free(fx), free(mif), free(px), free(py);
        return EMA_ENOMEM;
    }
    for (size_t k = 0; k < n; k++) {
        fx[k] = ema_frf_set_freq(s, k);
        for (size_t i = 0; i < s->n_frf; i++)
            mif[k] += cabs(s->h[k + i * n]);
    }
    /* Poles grouped by class: px/py hold class 0 first, then 1, 2, 3. */
    size_t start[5] = {0}, c = 0;
    for (int cls = 0; cls < 4; cls++) {
        start[cls] = c;
        for (size_t i = 0; i < np; i++)
            if (d->poles[i].cls == cls) {
                px[c] = d->poles[i].frequency_hz;
                py[c] = d->poles[i].order;
                c++;
            }
    }
    start[4] = c;
    static const char *const labels[] = {"new", "frequency", "frequency + damping", "stable"};
    static const int markers[] = {EMA_PLOT_MARKER_DOT, EMA_PLOT_MARKER_CROSS,
                                  EMA_PLOT_MARKER_PLUS, EMA_PLOT_MARKER_CIRCLE};
    ema_plot_series ser[5];
    memset(ser, 0, sizeof ser);
    for (int cls = 0; cls < 4; cls++) {
        ser[cls].x = px + start[cls];
        ser[cls].y = py + start[cls];
        ser[cls].n = start[cls + 1] - start[cls];
        ser[cls].label = labels[cls];
        ser[cls].style = EMA_PLOT_MARKERS;
        ser[cls].color = cls == 3 ? 4 : cls == 0 ? 7 : cls; /* new poles grey, as the report */
        ser[cls].marker = markers[cls];
    }
    ser[4].x = fx;
    ser[4].y = mif;
    ser[4].n = n;
    ser[4].label = "sum |H| (right axis)";
    ser[4].style = EMA_PLOT_LINE;
    ser[4].color = 0;
    ser[4].right_axis = 1;
    ema_plot_panel pan;
    memset(&pan, 0, sizeof pan);
    pan.title = "Stabilization diagram";
    pan.xlabel = "Frequency (Hz)";
    pan.ylabel = "Model order";
    pan.y2label = "Sum of |H| (FRF unit)";
    pan.y2log = 1;
    pan.xmin = d->band_hz[0];
    pan.xmax = d->band_hz[1];
    pan.ymin = NAN;
    pan.ymax = NAN;
    /* the curve below the legend, clear of the markers' upper part */
    ema_plot_log_limits(fx, mif, n, d->band_hz[0], d->band_hz[1], 0.55, 4, &pan.y2min,
                        &pan.y2max);
    pan.series = ser;
    pan.n_series = 5;
    ema_status st = ema_plot_panels(path, &pan, 1, 1200, 800, err);
    free(fx), free(mif), free(px), free(py);
    return st;
}

/* Range of the finite values added. */
typedef struct {
    double lo, hi;
    int any;
} range;

static void range_add(range *r, double x)
{
    if (!isfinite(x))
        return;
    if (!r->any || x < r->lo)
        r->lo = x;
    if (!r->any || x > r->hi)
        r->hi = x;
    r->any = 1;
}

/* "name lo..hi" (or "name v"), preceded by sep when something was printed before. */
static void range_print(FILE *fp, int *first, const char *name, const range *r, const char *fmt,
                        const char *unit)
{
    if (!r->any)
        return;
    fputs(*first ? " (" : ", ", fp);
    *first = 0;
    fprintf(fp, "%s", name);
    fprintf(fp, fmt, r->lo);
    if (r->hi > r->lo) {
        fputs("..", fp);
        fprintf(fp, fmt, r->hi);
    }
    fputs(unit, fp);
}

static const char *dir_suffix(int dir)
{
    return dir != EMA_DIR_RADIAL ? ema_direction_name(dir) : "";
}

/* Name one FRF, or the dead FRFs of one DOF, that screening found zero, constant or at the
 * noise floor, with the figures measured and what became of them. */
static void print_group(const char *in, const ema_frf_set *set, const ema_identify_result *res,
                        const unsigned char *pick, size_t count, size_t total, int side,
                        int node, int dir)
{
    range rough = {0, 0, 0}, coh = {0, 0, 0}, lev = {0, 0, 0};
    unsigned reasons = 0;
    int excluded = 0;
    size_t first = 0;
    for (size_t i = set->n_frf; i-- > 0;)
        if (pick[i]) {
            first = i;
            range_add(&rough, res->screen[i].roughness);
            range_add(&coh, res->screen[i].median_coherence);
            range_add(&lev, res->screen[i].level_db);
            reasons |= 1u << res->screen[i].verdict;
            excluded |= res->excluded[i];
        }
    FILE *fp = stderr;
    fprintf(fp, "ema modes: %s: ", in);
    if (count == 1 && total == 1) {
        fprintf(fp, "FRF %zu (response %d%s%s, reference %d%s%s)", first + 1,
                set->resp_node[first], set->resp_dir[first] != EMA_DIR_RADIAL ? " " : "",
                dir_suffix(set->resp_dir[first]), set->ref_node[first],
                set->ref_dir[first] != EMA_DIR_RADIAL ? " " : "", dir_suffix(set->ref_dir[first]));
    } else {
        fprintf(fp, "%s %d%s%s", side ? "reference" : "response", node,
                dir != EMA_DIR_RADIAL ? " " : "", dir_suffix(dir));
        const ema_point *p = ema_frf_set_point(set, node);
        if (p && p->part[0])
            fprintf(fp, " (%s)", p->part);
        fprintf(fp, ", all %zu FRFs", total);
    }
    int nr = 0;
    fputs(": ", fp);
    for (int v = EMA_FRF_ZERO; v <= EMA_FRF_NOISE; v++)
        if (reasons & (1u << v))
            fprintf(fp, "%s%s", nr++ ? " or " : "",
                    v == EMA_FRF_ZERO       ? "zero"
                    : v == EMA_FRF_CONSTANT ? "constant"
                                            : "at the noise floor");
    int open = 1;
    range_print(fp, &open, "roughness ", &rough, "%.2f", "");
    range_print(fp, &open, "median coherence ", &coh, "%.2f", "");
    if (!(reasons & (1u << EMA_FRF_ZERO)))
        range_print(fp, &open, "", &lev, "%.0f", " dB against the strongest FRF of the reference");
    if (!open)
        fputc(')', fp);
    fprintf(fp, "; %s\n", excluded ? "left out of the identification"
                                   : "kept: the ring needs every point of a DOF whose FRFs are "
                                     "mostly live");
}

/* Report the screening on stderr, grouped by DOF where every FRF of a DOF is dead. */
static void print_screening(const char *in, const ema_frf_set *set, const ema_identify_result *res)
{
    if (!res->screen)
        return;
    const size_t nf = set->n_frf;
    unsigned char *done = calloc(nf, 1), *pick = calloc(nf, 1);
    if (!done || !pick) {
        free(done), free(pick);
        return;
    }
    for (int side = 0; side < 2; side++)
        for (size_t i = 0; i < nf; i++) {
            int node = side ? set->ref_node[i] : set->resp_node[i];
            int dir = side ? set->ref_dir[i] : set->resp_dir[i];
            if (done[i] || res->screen[i].verdict == EMA_FRF_LIVE)
                continue;
            size_t total = 0, dead = 0;
            memset(pick, 0, nf);
            for (size_t j = 0; j < nf; j++) {
                int nj = side ? set->ref_node[j] : set->resp_node[j];
                int dj = side ? set->ref_dir[j] : set->resp_dir[j];
                if (nj != node || dj != dir)
                    continue;
                total++;
                if (res->screen[j].verdict != EMA_FRF_LIVE && !done[j])
                    dead++, pick[j] = 1;
            }
            if (total < 2 || dead < total)
                continue;
            print_group(in, set, res, pick, dead, total, side, node, dir);
            for (size_t j = 0; j < nf; j++)
                done[j] |= pick[j];
        }
    for (size_t i = 0; i < nf; i++) {
        if (done[i] || res->screen[i].verdict == EMA_FRF_LIVE)
            continue;
        memset(pick, 0, nf);
        pick[i] = 1;
        print_group(in, set, res, pick, 1, 1, 0, 0, 0);
    }
    free(done), free(pick);
}

/* A point in time: wall clock and CPU time of the process, seconds. */
typedef struct stamp {
    double wall_s, cpu_s;
} stamp;

static stamp stamp_now(void)
{
    struct timespec w, c;
    clock_gettime(CLOCK_MONOTONIC, &w);
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c);
    stamp s = {(double)w.tv_sec + 1e-9 * (double)w.tv_nsec,
               (double)c.tv_sec + 1e-9 * (double)c.tv_nsec};
    return s;
}

static ema_stage_time stage_between(stamp a, stamp b)
{
    ema_stage_time t = {b.wall_s - a.wall_s, b.cpu_s - a.cpu_s};
    return t;
}

/* One line per stage that was measured on its own (--timing), on stderr. */
static void print_timing(const char *in, ema_stage_time reading, const ema_identify_timing *t,
                         ema_stage_time writing, ema_stage_time total)
{
    const struct {
        const char *name;
        ema_stage_time v;
    } rows[] = {{"reading the input files", reading},
                {"screening and route", t->screening},
                {"impulse responses (inverse FFT, SVD)", t->impulse},
                {"least-squares matrix and QR", t->least_squares},
                {"poles of every order", t->poles},
                {"mode vectors of every order", t->mode_vectors},
                {"stabilization classes and selection", t->stabilization},
                {"LSFD, uncertainty, mode set", t->lsfd},
                {"every harmonic (poles to mode set)", t->per_wavenumber},
                {"identification (the stages above)", t->total},
                {"writing the outputs", writing},
                {"total", total}};
    fprintf(stderr, "ema modes: %s: timing (wall and CPU seconds):\n", in);
    for (size_t k = 0; k < sizeof rows / sizeof rows[0]; k++)
        if (isfinite(rows[k].v.wall_s) && isfinite(rows[k].v.cpu_s))
            fprintf(stderr, "ema modes: timing: %-38s wall %9.6f s  cpu %9.6f s\n", rows[k].name,
                    rows[k].v.wall_s, rows[k].v.cpu_s);
}

int cmd_modes(int argc, char **argv)
{
    static const struct option opts[] = {
        {"output", required_argument, NULL, 'o'}, {"method", required_argument, NULL, 'm'},
        {"band", required_argument, NULL, 'b'},   {"order-max", required_argument, NULL, 'P'},
        {"order-min", required_argument, NULL, 'p'}, {"select", required_argument, NULL, 's'},
        {"stab", required_argument, NULL, 'S'},   {"stab-csv", required_argument, NULL, 'C'},
        {"uff55", required_argument, NULL, 'U'},  {"campaign", required_argument, NULL, 'c'},
        {"no-residuals", no_argument, NULL, 'R'}, {"quiet", no_argument, NULL, 'q'},
        {"dimension", required_argument, NULL, 'D'}, {"weight", required_argument, NULL, 'W'},
        {"clear-diagram", no_argument, NULL, 'K'}, {"wavenumber", no_argument, NULL, 'w'},
        {"no-wavenumber", no_argument, NULL, 'N'}, {"no-screen", no_argument, NULL, 'Z'},
        {"timing", no_argument, NULL, 'T'},       {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0}};
    const stamp t_start = stamp_now();
    const char *out = NULL, *stab = NULL, *stab_csv = NULL, *uff55 = NULL, *campaign = NULL;
    ema_identify_config ic = ema_identify_config_default();
    ema_modal_config *cfg = &ic.modal;
    double sel[MAX_SELECT];
    int n_sel = 0, quiet = 0, wavenumber = 0, no_wavenumber = 0, timing = 0;
    char *end;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:qh", opts, NULL)) != -1) {
        switch (c) {
        case 'o': out = optarg; break;
        case 'm':
            if (strcmp(optarg, "lsce") && strcmp(optarg, "plscf"))
                return cli_usage(CMD, "--method %s: expected lsce or plscf", optarg);
            ic.method = strcmp(optarg, "lsce") == 0 ? 1 : 2;
            break;
        case 'b':
            if (cli_parse_range(optarg, &cfg->band_hz[0], &cfg->band_hz[1]) ||
                !(cfg->band_hz[0] >= 0) || !(cfg->band_hz[1] > cfg->band_hz[0]))
                return cli_usage(CMD, "--band %s: expected LO:HI in Hz with 0 <= LO < HI", optarg);
            break;
        case 'P':
        case 'p': {
            long v = strtol(optarg, &end, 10);
            if (*end || end == optarg || v < 1 || v > 2000)
                return cli_usage(CMD, "--order-%s %s: expected an integer in 1..2000",
                                 c == 'P' ? "max" : "min", optarg);
            if (c == 'P')
                cfg->order_max = (int)v, ic.order_max_given = 1;
            else
                cfg->order_min = (int)v;
            break;
        }
        case 's':
            n_sel = cli_parse_list(optarg, sel, MAX_SELECT);
            if (n_sel <= 0)
                return cli_usage(CMD, "--select %s: expected frequencies in Hz, F1,F2,...", optarg);
            for (int i = 0; i < n_sel; i++)
                if (!(sel[i] > 0))
                    return cli_usage(CMD, "--select: %g Hz: expected > 0", sel[i]);
            break;
        case 'S': stab = optarg; break;
        case 'C': stab_csv = optarg; break;
        case 'U': uff55 = optarg; break;
        case 'c': campaign = optarg; break;
        case 'R': ic.residuals = 0; break;
        case 'D':
            if (!strcmp(optarg, "larger"))
                cfg->plscf_dimension = EMA_PLSCF_DIM_LARGER;
            else if (!strcmp(optarg, "smaller"))
                cfg->plscf_dimension = EMA_PLSCF_DIM_SMALLER;
            else if (!strcmp(optarg, "references"))
                cfg->plscf_dimension = EMA_PLSCF_DIM_REFERENCES;
            else
                return cli_usage(CMD, "--dimension %s: expected larger, smaller or references",
                                 optarg);
            break;
        case 'K': cfg->plscf_clear_diagram = 1; break;
        case 'w': wavenumber = 1; break;
        case 'N': no_wavenumber = 1; break;
        case 'Z': ic.screen = 0; break;
        case 'T': timing = 1; break;
        case 'W':
            if (!strcmp(optarg, "unit"))
                cfg->plscf_weighting = EMA_PLSCF_WEIGHT_UNIT;
            else if (!strcmp(optarg, "coherence"))
                cfg->plscf_weighting = EMA_PLSCF_WEIGHT_COHERENCE;
            else
                return cli_usage(CMD, "--weight %s: expected unit or coherence", optarg);
            break;
        case 'q': quiet = 1; break;
        case 'h': usage(stdout); return 0;
        default: return cli_usage(CMD, "unknown option");
        }
    }
    if (optind != argc - 1)
        return cli_usage(CMD, "expected one FRF file (UFF)");
    if (!out)
        return cli_usage(CMD, "-o MODES.json is required");
    if (wavenumber && no_wavenumber)
        return cli_usage(CMD, "--wavenumber and --no-wavenumber: choose one");
    if (wavenumber && n_sel > 0)
        return cli_usage(CMD, "--select and --wavenumber: choose one");
    ic.route = wavenumber ? EMA_ROUTE_WAVENUMBER
                          : no_wavenumber || n_sel > 0 ? EMA_ROUTE_WHOLE_SET : EMA_ROUTE_AUTO;
    if (cfg->order_min > cfg->order_max &&
        (ic.order_max_given || ic.method != 2 || ic.route == EMA_ROUTE_WAVENUMBER))
        return cli_usage(CMD, "--order-min %d is above --order-max %d", cfg->order_min,
                         cfg->order_max);
    if (stab) {
        const char *dot = strrchr(stab, '.');
        if (!dot || (strcasecmp(dot, ".svg") && strcasecmp(dot, ".png")))
            return cli_usage(CMD, "--stab %s: expected a .svg or .png file", stab);
    }
    if (n_sel > 0)
        ic.select_hz = sel, ic.n_select = (size_t)n_sel;
    const char *in = argv[optind];
    ema_error err;
    ema_error_clear(&err);
    ema_frf_set *set = NULL;
    ema_campaign *camp = NULL;
    ema_identify_result res;
    memset(&res, 0, sizeof res);
    int rc = EXIT_RUNTIME;
    if (campaign && ema_campaign_read(campaign, &camp, &err))
        goto fail;
    if (cli_read_frf_set(CMD, in, &set, &err))
        goto fail;
    if (camp && ema_frf_set_set_points(set, camp->points, camp->n_points, &err))
        goto fail;
    const stamp t_read = stamp_now();
    int progress = cli_progress_enabled(quiet);
    if (progress)
        cli_progress(CMD, "%s: identifying", in);
    ema_status pst = ema_identify(set, &ic, &res, &err);
    if (progress)
        cli_progress_done();
    if (pst) {
        cli_prefix_error(&err, in);
        goto fail;
    }
    print_screening(in, set, &res);
    const ema_mode_set *ms = res.modes;
    const stamp t_written0 = stamp_now();
    if (!quiet) {
        if (!strcmp(ms->route, "wavenumber"))
            fprintf(stderr, "ema modes: %s: identified per circumferential wavenumber over a ring "
                    "of %d points (%s)\n", in, ms->ring_points, ms->method);
        else
            fprintf(stderr, "ema modes: %s: identified on the whole set (%s)%s%s\n", in,
                    ms->method, res.note[0] ? "; " : "", res.note);
    }
    if (stab_csv) {
        cli_register_output(stab_csv);
        if (ema_stab_write_csv(res.diagram, stab_csv, &err))
            goto fail;
    }
    if (stab) {
        cli_register_output(stab);
        if (draw_stab(stab, res.diagram, res.used, &err))
            goto fail;
    }
    if (uff55) {
        cli_register_output(uff55);
        if (ema_uff_write_modes(uff55, ms, &err))
            goto fail;
    }
    cli_register_output(out);
    if (ema_modes_write(out, ms, &err))
        goto fail;
    if (!quiet && strcmp(out, "-") != 0)
        for (size_t k = 0; k < ms->n_modes; k++) {
            const ema_mode *m = &ms->modes[k];
            fprintf(stderr, "mode %2d: %9.3f Hz", m->index, m->frequency_hz);
            if (isfinite(m->frequency_uncertainty_hz))
                fprintf(stderr, " +- %6.3f", m->frequency_uncertainty_hz);
            fprintf(stderr, "  damping %.4f  MPC %.3f  MPD %5.1f deg", m->damping_ratio, m->mpc,
                    m->mpd_deg);
            if (m->n >= 0)
                fprintf(stderr, "  n %d", m->n);
            fprintf(stderr, "%s\n", m->contaminated == 1 ? "  contaminated" : "");
        }
    if (timing) {
        const stamp t_end = stamp_now();
        print_timing(in, stage_between(t_start, t_read), &res.timing,
                     stage_between(t_written0, t_end), stage_between(t_start, t_end));
    }
    rc = 0;
    goto done;
fail:
    rc = cli_fail(CMD, &err);
done:
    ema_identify_result_free(&res);
    ema_frf_set_free(set);
    ema_campaign_free(camp);
    return rc;
}
