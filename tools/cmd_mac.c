/* ema mac: MAC / AutoMAC tables, one-to-one mode pairing and COMAC between ema-modes-1 files. */
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "ema/mac.h"
#include "ema/plot.h"

static const char *const CMD = "mac";

static void usage(FILE *out)
{
    fprintf(out,
            "Usage: ema mac A.json [B.json] -o MAC.csv [options]\n"
            "MAC of the modes of A against those of B (AutoMAC of A without B), the one-to-one\n"
            "pairing that maximises the total MAC, and COMAC. A and B are ema-modes-1 files.\n\n"
            "  -o, --output FILE      MAC matrix as CSV (\"-\" = stdout): rows A, columns B, mode\n"
            "                         frequencies (Hz) as headers\n"
            "      --md FILE          the matrix (and the pairs) as a Markdown table\n"
            "      --plot FILE        heatmap with the values in the cells (.svg or .png)\n"
            "      --pairs FILE       pair table as CSV\n"
            "      --comac FILE       COMAC per DOF as CSV\n"
            "      --parts LIST       use only the DOFs of these parts (tread,sidewall,rim)\n"
            "      --threshold MAC    flag pairs below this MAC (default 0.8)\n"
            "      --match HOW        DOF correspondence: auto (default), node, geometry\n"
            "      --angle-tol DEG    geometry matching: largest angle difference (default 5)\n"
            "      --no-doublets      plain MAC also for doublets (no subspace MAC)\n"
            "      --doublet-tol REL  relative frequency gap under which a doublet is not\n"
            "                         resolved (default 0.002; with family and n also a gap\n"
            "                         within the half-power bandwidth)\n"
            "  -q, --quiet            do not print the pair table\n"
            "      --help             this text\n"
            "      --version          print the version\n\n"
            "The pair table (stdout unless -q or -o -): index and frequency (Hz) of A and B,\n"
            "frequency difference (%%), MAC, and a flag when the MAC is below the threshold.\n"
            "See docs/mac.md and ema-mac(1).\n");
}

static void fmt_value(char *buf, size_t cap, double v, const char *fmt)
{
    if (isfinite(v))
        snprintf(buf, cap, fmt, v);
    else
        buf[0] = '\0';
}

static ema_status write_comac_csv(const char *path, const ema_mac_result *r, ema_error *err)
{
    ema_outfile of;
    ema_status st = ema_outfile_open(&of, path, err);
    if (st)
        return st;
    fprintf(of.fp, "node_a,node_b,direction,comac\n");
    for (size_t d = 0; d < r->n_dof; d++) {
        char v[32];
        fmt_value(v, sizeof v, r->comac ? r->comac[d] : NAN, "%.6f");
        fprintf(of.fp, "%d,%d,%s,%s\n", r->dof_node_a[d], r->dof_node_b[d],
                ema_direction_name(r->dof_dir[d]), v);
    }
    return ema_outfile_commit(&of, err);
}

static ema_status write_md(const char *path, const ema_mode_set *a, const ema_mode_set *b,
                           const ema_mac_result *r, int automac, double threshold,
                           ema_error *err)
{
    ema_outfile of;
    ema_status st = ema_outfile_open(&of, path, err);
    if (st)
        return st;
    fprintf(of.fp, "%s over %zu DOFs (matched by %s).\n\n", automac ? "AutoMAC" : "MAC",
            r->n_dof, r->match == EMA_MAC_MATCH_GEOMETRY ? "part and angle" : "node");
    fprintf(of.fp, "| A \\ B |");
    for (size_t j = 0; j < r->n_b; j++)
        fprintf(of.fp, " %d: %.2f Hz |", b->modes[j].index, b->modes[j].frequency_hz);
    fprintf(of.fp, "\n| --- |");
    for (size_t j = 0; j < r->n_b; j++)
        fprintf(of.fp, " ---: |");
    fputc('\n', of.fp);
    for (size_t i = 0; i < r->n_a; i++) {
        fprintf(of.fp, "| %d: %.2f Hz |", a->modes[i].index, a->modes[i].frequency_hz);
        for (size_t j = 0; j < r->n_b; j++) {
            char v[32];
            fmt_value(v, sizeof v, r->mac[i + j * r->n_a], "%.2f");
            fprintf(of.fp, " %s |", v[0] ? v : "-");
        }
        fputc('\n', of.fp);
    }
    if (r->n_pairs) {
        fprintf(of.fp, "\nPairs (one-to-one, maximum total MAC; flagged below %.2f):\n\n"
                       "| A | f_A (Hz) | B | f_B (Hz) | df (%%) | MAC | flag |\n"
                       "| ---: | ---: | ---: | ---: | ---: | ---: | --- |\n",
                threshold);
        for (size_t p = 0; p < r->n_pairs; p++) {
            const ema_mac_pair *q = &r->pairs[p];
            fprintf(of.fp, "| %d | %.2f | %d | %.2f | %+.2f | %.3f | %s%s |\n", q->index_a,
                    q->f_a_hz, q->index_b, q->f_b_hz, q->df_pct, q->mac, q->below ? "low" : "",
                    q->doublet ? (q->below ? ", doublet" : "doublet") : "");
        }
    }
    return ema_outfile_commit(&of, err);
}

static ema_status write_plot(const char *path, const ema_mode_set *a, const ema_mode_set *b,
                             const ema_mac_result *r, int automac, ema_error *err)
{
    char (*rl)[32] = calloc(r->n_a, sizeof *rl), (*cl)[32] = calloc(r->n_b, sizeof *cl);
    const char **rp = calloc(r->n_a, sizeof *rp), **cp = calloc(r->n_b, sizeof *cp);
    ema_status st;
    if (!rl || !cl || !rp || !cp) {
        st = EMA_ENOMEM;
        if (err) {
            err->status = st;
            snprintf(err->detail, sizeof err->detail, "%s: out of memory", path);
        }
        goto done;
    }
    for (size_t i = 0; i < r->n_a; i++) {
        snprintf(rl[i], sizeof rl[i], "%d: %.1f Hz", a->modes[i].index, a->modes[i].frequency_hz);
        rp[i] = rl[i];
    }
    for (size_t j = 0; j < r->n_b; j++) {
        snprintf(cl[j], sizeof cl[j], "%.1f", b->modes[j].frequency_hz);
        cp[j] = cl[j];
    }
    char title[96];
    snprintf(title, sizeof title, "%s (%zu DOFs)", automac ? "AutoMAC" : "MAC", r->n_dof);
    st = ema_plot_heatmap(path, title, r->mac, r->n_a, r->n_b, rp, cp,
                          automac ? "Mode, A (Hz)" : "Mode of B (Hz)", "Mode of A", 1, 0, 0, err);
done:
    free(rl);
    free(cl);
    free(rp);
    free(cp);
    return st;
}

static void print_pairs(FILE *out, const ema_mac_result *r)
{
    fprintf(out, "%7s %10s %7s %10s %8s %7s  %s\n", "A", "f_A_Hz", "B", "f_B_Hz", "df_%",
            "MAC", "flag");
    for (size_t p = 0; p < r->n_pairs; p++) {
        const ema_mac_pair *q = &r->pairs[p];
        fprintf(out, "%7d %10.3f %7d %10.3f %+8.2f %7.3f  %s%s\n", q->index_a, q->f_a_hz,
                q->index_b, q->f_b_hz, q->df_pct, q->mac, q->below ? "LOW" : "",
                q->doublet ? (q->below ? ",doublet" : "doublet") : "");
    }
}

int cmd_mac(int argc, char **argv)
{
    enum { O_MD = 1000, O_PLOT, O_PAIRS, O_COMAC, O_PARTS, O_THR, O_MATCH, O_ATOL, O_NODBL,
           O_DTOL, O_HELP, O_VERSION };
    static const struct option opts[] = {
        {"output", required_argument, NULL, 'o'}, {"md", required_argument, NULL, O_MD},
        {"plot", required_argument, NULL, O_PLOT}, {"pairs", required_argument, NULL, O_PAIRS},
        {"comac", required_argument, NULL, O_COMAC}, {"parts", required_argument, NULL, O_PARTS},
        {"threshold", required_argument, NULL, O_THR},
        {"match", required_argument, NULL, O_MATCH},
        {"angle-tol", required_argument, NULL, O_ATOL},
        {"no-doublets", no_argument, NULL, O_NODBL},
        {"doublet-tol", required_argument, NULL, O_DTOL}, {"quiet", no_argument, NULL, 'q'},
        {"help", no_argument, NULL, O_HELP}, {"version", no_argument, NULL, O_VERSION},
        {NULL, 0, NULL, 0},
    };
    const char *out_csv = NULL, *out_md = NULL, *out_plot = NULL, *out_pairs = NULL,
               *out_comac = NULL;
    int quiet = 0;
    ema_mac_config cfg;
    ema_mac_config_default(&cfg);
    optind = 1;
    int c;
    while ((c = getopt_long(argc, argv, "o:q", opts, NULL)) != -1) {
        switch (c) {
        case 'o': out_csv = optarg; break;
        case O_MD: out_md = optarg; break;
        case O_PLOT: out_plot = optarg; break;
        case O_PAIRS: out_pairs = optarg; break;
        case O_COMAC: out_comac = optarg; break;
        case O_PARTS: cfg.parts = optarg; break;
        case O_THR:
            if (cli_parse_double(optarg, &cfg.threshold) || cfg.threshold < 0 || cfg.threshold > 1)
                return cli_usage(CMD, "--threshold %s: expected a number in [0, 1]", optarg);
            break;
        case O_MATCH:
            if (strcmp(optarg, "auto") == 0)
                cfg.match = EMA_MAC_MATCH_AUTO;
            else if (strcmp(optarg, "node") == 0)
                cfg.match = EMA_MAC_MATCH_NODE;
            else if (strcmp(optarg, "geometry") == 0)
                cfg.match = EMA_MAC_MATCH_GEOMETRY;
            else
                return cli_usage(CMD, "--match %s: expected auto, node or geometry", optarg);
            break;
        case O_ATOL:
            if (cli_parse_double(optarg, &cfg.angle_tol_deg) || cfg.angle_tol_deg <= 0 ||
                cfg.angle_tol_deg > 180)
                return cli_usage(CMD, "--angle-tol %s: expected degrees in (0, 180]", optarg);
            break;
        case O_NODBL: cfg.doublets = 0; break;
        case O_DTOL:
            if (cli_parse_double(optarg, &cfg.doublet_rel_tol) || cfg.doublet_rel_tol < 0 ||
                cfg.doublet_rel_tol >= 1)
                return cli_usage(CMD, "--doublet-tol %s: expected a fraction in [0, 1)", optarg);
            break;
        case 'q': quiet = 1; break;
        case O_HELP: usage(stdout); return 0;
        case O_VERSION: printf("ema %s\n", ema_version()); return 0;
        default: return cli_usage(CMD, "unknown option");
        }
    }
    int n_in = argc - optind;
    if (n_in < 1 || n_in > 2)
        return cli_usage(CMD, "expected one or two mode files (A.json [B.json])");
    if (!out_csv)
        return cli_usage(CMD, "missing -o MAC.csv");
    const char *path_a = argv[optind], *path_b = n_in == 2 ? argv[optind + 1] : NULL;
    if (path_b && strcmp(path_a, "-") == 0 && strcmp(path_b, "-") == 0)
        return cli_usage(CMD, "only one input can be stdin");
    const char *outs[5] = {out_csv, out_md, out_plot, out_pairs, out_comac};
    int n_stdout = 0;
    for (int i = 0; i < 5; i++)
        if (outs[i]) {
            if (strcmp(outs[i], "-") == 0)
                n_stdout++;
            for (int k = 0; k < i; k++)
                if (outs[k] && strcmp(outs[k], "-") && strcmp(outs[i], outs[k]) == 0)
                    return cli_usage(CMD, "%s: given for two outputs", outs[i]);
        }
    if (n_stdout > 1)
        return cli_usage(CMD, "only one output can be stdout");
    if (out_plot && strcmp(out_plot, "-") == 0)
        return cli_usage(CMD, "--plot needs a file name ending in .svg or .png");
    if (!path_b && (out_pairs || out_comac))
        return cli_usage(CMD, "--pairs and --comac need two mode files");

    ema_error err;
    ema_error_clear(&err);
    ema_mode_set *a = NULL, *b = NULL;
    ema_mac_result *r = NULL;
    int rc = EXIT_RUNTIME;
    if (ema_modes_read(path_a, &a, &err) || (path_b && ema_modes_read(path_b, &b, &err))) {
        cli_fail(CMD, &err);
        goto done;
    }
    if (ema_mac_compute(a, b, &cfg, &r, &err)) {
        if (path_b)
            cli_error(CMD, "%s, %s: %s", path_a, path_b, err.detail);
        else
            cli_error(CMD, "%s: %s", path_a, err.detail);
        goto done;
    }
    const ema_mode_set *bb = b ? b : a;
    for (int i = 0; i < 5; i++)
        if (outs[i])
            cli_register_output(outs[i]);
    if (ema_mac_write_csv(out_csv, a, bb, r, &err) ||
        (out_md && write_md(out_md, a, bb, r, !b, cfg.threshold, &err)) ||
        (out_pairs && ema_mac_write_pairs_csv(out_pairs, r, &err)) ||
        (out_comac && write_comac_csv(out_comac, r, &err)) ||
        (out_plot && write_plot(out_plot, a, bb, r, !b, &err))) {
        cli_fail(CMD, &err);
        goto done;
    }
    if (b && !quiet && n_stdout == 0)
        print_pairs(stdout, r);
    rc = fflush(stdout) == 0 ? 0 : EXIT_RUNTIME;
done:
    ema_mac_result_free(r);
    ema_mode_set_free(a);
    ema_mode_set_free(b);
    return rc;
}
