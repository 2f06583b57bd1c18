/* ema modes: modal parameters from an FRF set (LSCE poles over model orders, stabilization,
 * automatic or manual selection, LSFD shapes) written as ema-modes-1. */
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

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
            "      --method NAME     lsce (default) or plscf (default with --wavenumber)\n"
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
            "      --campaign FILE   take the point geometry from an ema-campaign-1 file\n"
            "      --no-residuals    fit no lower/upper residuals in LSFD\n"
            "      --dimension SIDE  plscf: matrix dimension m of a responses x references grid,\n"
            "                        larger (default), smaller or references\n"
            "      --weight W        plscf: unit (default) or coherence (1/variance)\n"
            "      --clear-diagram   plscf: basis exp(-i w dt) with A_p = I: computational poles\n"
            "                        unstable (a clear diagram), poles less accurate\n"
            "      --wavenumber      split FRFs over a ring of uniformly spaced points (angles\n"
            "                        from --campaign) into circumferential harmonics cos/sin(n\n"
            "                        theta) and identify each apart (axisymmetric structures:\n"
            "                        separates close modes of different wavenumber)\n"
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
        ser[cls].color = cls == 3 ? 4 : cls;
        ser[cls].marker = markers[cls];
    }
    ser[4].x = fx;
    ser[4].y = mif;
    ser[4].n = n;
    ser[4].label = "sum |H|";
    ser[4].style = EMA_PLOT_LINE;
    ser[4].color = 7;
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
    pan.y2min = NAN;
    pan.y2max = NAN;
    pan.series = ser;
    pan.n_series = 5;
    ema_status st = ema_plot_panels(path, &pan, 1, 1200, 800, err);
    free(fx), free(mif), free(px), free(py);
    return st;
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
        {"help", no_argument, NULL, 'h'},         {NULL, 0, NULL, 0}};
    const char *out = NULL, *stab = NULL, *stab_csv = NULL, *uff55 = NULL, *campaign = NULL;
    const char *method = "lsce";
    ema_modal_config cfg = ema_modal_config_default();
    double sel[MAX_SELECT];
    int n_sel = 0, quiet = 0, residuals = 1, order_max_given = 0, wavenumber = 0;
    int method_given = 0;
    char *end;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:qh", opts, NULL)) != -1) {
        switch (c) {
        case 'o': out = optarg; break;
        case 'm':
            if (strcmp(optarg, "lsce") && strcmp(optarg, "plscf"))
                return cli_usage(CMD, "--method %s: expected lsce or plscf", optarg);
            method = optarg;
            method_given = 1;
            break;
        case 'b':
            if (cli_parse_range(optarg, &cfg.band_hz[0], &cfg.band_hz[1]) ||
                !(cfg.band_hz[0] >= 0) || !(cfg.band_hz[1] > cfg.band_hz[0]))
                return cli_usage(CMD, "--band %s: expected LO:HI in Hz with 0 <= LO < HI", optarg);
            break;
        case 'P':
        case 'p': {
            long v = strtol(optarg, &end, 10);
            if (*end || end == optarg || v < 1 || v > 2000)
                return cli_usage(CMD, "--order-%s %s: expected an integer in 1..2000",
                                 c == 'P' ? "max" : "min", optarg);
            if (c == 'P')
                cfg.order_max = (int)v, order_max_given = 1;
            else
                cfg.order_min = (int)v;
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
        case 'R': residuals = 0; break;
        case 'D':
            if (!strcmp(optarg, "larger"))
                cfg.plscf_dimension = EMA_PLSCF_DIM_LARGER;
            else if (!strcmp(optarg, "smaller"))
                cfg.plscf_dimension = EMA_PLSCF_DIM_SMALLER;
            else if (!strcmp(optarg, "references"))
                cfg.plscf_dimension = EMA_PLSCF_DIM_REFERENCES;
            else
                return cli_usage(CMD, "--dimension %s: expected larger, smaller or references",
                                 optarg);
            break;
        case 'K': cfg.plscf_clear_diagram = 1; break;
        case 'w': wavenumber = 1; break;
        case 'W':
            if (!strcmp(optarg, "unit"))
                cfg.plscf_weighting = EMA_PLSCF_WEIGHT_UNIT;
            else if (!strcmp(optarg, "coherence"))
                cfg.plscf_weighting = EMA_PLSCF_WEIGHT_COHERENCE;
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
    if (wavenumber && !method_given)
        method = "plscf";
    int plscf = strcmp(method, "plscf") == 0;
    if (wavenumber && n_sel > 0)
        return cli_usage(CMD, "--select and --wavenumber: choose one");
    if (cfg.order_min > cfg.order_max && (order_max_given || !plscf || wavenumber))
        return cli_usage(CMD, "--order-min %d is above --order-max %d", cfg.order_min,
                         cfg.order_max);
    if (stab) {
        const char *dot = strrchr(stab, '.');
        if (!dot || (strcasecmp(dot, ".svg") && strcasecmp(dot, ".png")))
            return cli_usage(CMD, "--stab %s: expected a .svg or .png file", stab);
    }
    const char *in = argv[optind];
    ema_error err;
    ema_error_clear(&err);
    ema_frf_set *set = NULL;
    ema_stab_diagram *d = NULL;
    ema_lsfd_result *fit = NULL;
    ema_mode_set *ms = NULL;
    ema_campaign *camp = NULL;
    double complex *lam = NULL;
    size_t n = 0;
    int rc = EXIT_RUNTIME;
    if (campaign && ema_campaign_read(campaign, &camp, &err))
        goto fail;
    if (cli_read_frf_set(CMD, in, &set, &err))
        goto fail;
    if (camp && ema_frf_set_set_points(set, camp->points, camp->n_points, &err))
        goto fail;
    int progress = cli_progress_enabled(quiet);
    if (progress)
        cli_progress(CMD, "%s: poles of orders %d..%d", in, cfg.order_min, cfg.order_max);
    ema_status pst;
    if (wavenumber) {
        ema_wavenumber_config wc = ema_wavenumber_config_default();
        wc.plscf = plscf;
        wc.residuals = residuals;
        pst = ema_wavenumber_modes(set, &cfg, NULL, &wc, &ms, &d, &fit, &err);
    } else {
        if (plscf && !order_max_given) {
            cfg.order_max = ema_plscf_default_order_max(set, &cfg);
            if (cfg.order_max < cfg.order_min)
                cfg.order_max = cfg.order_min;
        }
        pst = (plscf ? ema_plscf_poles : ema_lsce_poles)(set, &cfg, &d, &err);
    }
    if (progress)
        cli_progress_done();
    if (pst) {
        cli_prefix_error(&err, in);
        goto fail;
    }
    if (!wavenumber) {
        if (n_sel > 0) {
            lam = calloc((size_t)n_sel, sizeof *lam);
            if (!lam) {
                err.status = EMA_ENOMEM;
                snprintf(err.detail, sizeof err.detail, "out of memory");
                goto fail;
            }
            if (ema_stab_pick(d, sel, (size_t)n_sel, lam, &err)) {
                cli_prefix_error(&err, in);
                goto fail;
            }
            n = (size_t)n_sel;
        } else if (ema_stab_select(d, NULL, &lam, &n, &err)) {
            cli_prefix_error(&err, in);
            goto fail;
        }
        if (ema_lsfd_fit(set, cfg.band_hz, lam, n, residuals, &fit, &err) ||
            ema_modal_modes(set, fit, method, &ms, &err)) {
            cli_prefix_error(&err, in);
            goto fail;
        }
    }
    if (stab_csv) {
        cli_register_output(stab_csv);
        if (ema_stab_write_csv(d, stab_csv, &err))
            goto fail;
    }
    if (stab) {
        cli_register_output(stab);
        if (draw_stab(stab, d, set, &err))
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
        for (size_t k = 0; k < ms->n_modes; k++)
            fprintf(stderr, "mode %2d: %9.3f Hz  damping %.4f  MPC %.3f  MPD %5.1f deg\n",
                    ms->modes[k].index, ms->modes[k].frequency_hz, ms->modes[k].damping_ratio,
                    ms->modes[k].mpc, ms->modes[k].mpd_deg);
    rc = 0;
    goto done;
fail:
    rc = cli_fail(CMD, &err);
done:
    free(lam);
    ema_mode_set_free(ms);
    ema_lsfd_result_free(fit);
    ema_stab_diagram_free(d);
    ema_frf_set_free(set);
    ema_campaign_free(camp);
    return rc;
}
