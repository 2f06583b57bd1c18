/* ema report: the whole chain on a campaign (FRFs, modes, synthesis, MAC, tire fit, diagnosis),
 * every stage's files kept in one folder, and a self-contained HTML report built from them. */
#include <dirent.h>
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"
#include "ema/plot.h"
#include "ema/report.h"

#define CMD "report"

static void usage(FILE *out)
{
    fprintf(out,
            "Usage: ema report CAMPAIGN.json -o DIR [OPTIONS]\n"
            "Run the whole chain on a campaign and write an HTML report: FRFs with coherence and\n"
            "synthesis, the stabilization diagram, the mode table and shapes, MAC matrices, the\n"
            "tire model against the test and the diagnosis. Every stage's files stay in DIR\n"
            "(FRF.uff, frf-report.json, modes.json, stabilization.csv, synth.uff,\n"
            "synth-errors.csv, mac.csv, tire-params.json, tire-fit.csv, ..., diagnosis.json);\n"
            "DIR/index.html is built from them alone, with the plots inlined as SVG (each also\n"
            "written as DIR/<plot>.png). The page needs no network and no scripts.\n\n"
            "  -o, --output DIR      report folder (created if missing), required\n"
            "      --params P.json   ema-tire-1 start parameters of the tire fit (default: the\n"
            "                        GL073A 16.00R20 values)\n"
            "      --method NAME     pole estimator: lsce or plscf (default, as ema modes: plscf\n"
            "                        per wavenumber, lsce on the whole set)\n"
            "      --wavenumber      identify per circumferential harmonic of the ring of impact\n"
            "                        points (the default when the points form a ring); an error\n"
            "                        without a ring\n"
            "      --no-wavenumber   identify on the whole set even over a ring\n"
            "      --band LO:HI      modal band, Hz (default: the whole FRF axis)\n"
            "      --order-max P     highest model order (default as ema modes: 60; plscf on\n"
            "                        the whole set about 120 poles at the highest order)\n"
            "  -j, --threads N       FRF worker threads (default: one per core)\n"
            "  -q, --quiet           no progress, do not print the report's path\n"
            "  -h, --help            this text\n\n"
            "Stages that cannot run (too few classified modes for the tire fit, a stage not\n"
            "part of this build) are skipped with a note in the report. Exit status: 0 ok,\n"
            "1 runtime error (no index.html is written), 2 usage.\n");
}

typedef struct prog {
    int on;
    double t0;
} prog;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void on_progress(void *ctx, const char *stage, double f)
{
    prog *p = ctx;
    if (p->on)
        cli_progress(CMD, "%-10s %3.0f %%  %5.1f s", stage, 100 * f, now_s() - p->t0);
}

static const char *const STAGE_FILES[] = {
    "index.html", "FRF.uff", "frf-report.json", "modes.json", "stabilization.csv", "synth.uff",
    "synth-errors.csv", "mac.csv", "tire-params.json", "tire-fit.csv", "tire-fit-params.csv",
    "tire-model.csv", "model-modes.json", "mac-model.csv", "mac-model-pairs.csv",
    "diagnosis.json", "diagnosis.md"};

/* Plots of an earlier run: frf-*, mode-*, stabilization, mac, mac-model, tire-model, diagnosis
 * as .svg or .png. Returns 0, or -1 with the message printed. */
static int remove_old_plots(const char *dir)
{
    static const char *const prefix[] = {"frf-", "mode-", "stabilization.", "mac.", "mac-model.",
                                         "tire-model.", "diagnosis."};
    DIR *d = opendir(dir);
    if (!d) {
        cli_error(CMD, "%s: cannot read folder: %s", dir, strerror(errno));
        return -1;
    }
    int rc = 0;
    for (struct dirent *e; rc == 0 && (e = readdir(d));) {
        size_t l = strlen(e->d_name);
        if (l < 5 || (strcmp(e->d_name + l - 4, ".svg") && strcmp(e->d_name + l - 4, ".png")))
            continue;
        for (size_t k = 0; k < sizeof prefix / sizeof prefix[0]; k++)
            if (strncmp(e->d_name, prefix[k], strlen(prefix[k])) == 0) {
                char path[4400];
                snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
                if (remove(path) != 0 && errno != ENOENT) {
                    cli_error(CMD, "%s: cannot remove the earlier file: %s", path,
                              strerror(errno));
                    rc = -1;
                }
                break;
            }
    }
    closedir(d);
    return rc;
}

#ifdef EMA_HAVE_CMD_DIAGNOSE
/* The diagnosis, through the diagnose command itself. */
static void run_diagnose(const char *dir, const char *campaign, const char *params,
                         ema_report_log *log)
{
    char modes[4200], frf[4200], out[4200], md[4200];
    snprintf(modes, sizeof modes, "%s/modes.json", dir);
    snprintf(frf, sizeof frf, "%s/FRF.uff", dir);
    snprintf(out, sizeof out, "%s/diagnosis.json", dir);
    snprintf(md, sizeof md, "%s/diagnosis.md", dir);
    char *argv[] = {"diagnose", "--measured", modes, "--frf", frf, "--campaign", (char *)campaign,
                    "-o", out, "--md", md, "-q", NULL, NULL, NULL};
    int argc = (int)(sizeof argv / sizeof argv[0]) - 3;
    if (params) {
        argv[argc++] = "--params";
        argv[argc++] = (char *)params;
    }
    double t0 = now_s();
    fflush(stdout);
    int rc = cmd_diagnose(argc, argv);
    char note[128];
    if (rc == 0)
        ema_report_log_add(log, "diagnose", 1, "ema diagnose on modes.json with FRF.uff",
                           "diagnosis.json diagnosis.md", now_s() - t0);
    else {
        snprintf(note, sizeof note, "ema diagnose failed (exit status %d, message above)", rc);
        remove(out);
        ema_report_log_add(log, "diagnose", 0, note, NULL, now_s() - t0);
    }
}
#endif

int cmd_report(int argc, char **argv)
{
    enum { O_PARAMS = 1000, O_METHOD, O_BAND, O_ORDER, O_WAVENUMBER, O_NO_WAVENUMBER };
    static const struct option opts[] = {
        {"output", required_argument, NULL, 'o'},   {"params", required_argument, NULL, O_PARAMS},
        {"method", required_argument, NULL, O_METHOD}, {"band", required_argument, NULL, O_BAND},
        {"order-max", required_argument, NULL, O_ORDER},
        {"wavenumber", no_argument, NULL, O_WAVENUMBER},
        {"no-wavenumber", no_argument, NULL, O_NO_WAVENUMBER},
        {"threads", required_argument, NULL, 'j'},  {"quiet", no_argument, NULL, 'q'},
        {"help", no_argument, NULL, 'h'},           {NULL, 0, NULL, 0}};
    ema_report_config cfg;
    ema_report_config_default(&cfg);
    int quiet = 0, c;
    char *end;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:j:qh", opts, NULL)) != -1) {
        switch (c) {
        case 'o': cfg.out_dir = optarg; break;
        case O_PARAMS: cfg.params_path = optarg; break;
        case O_METHOD:
            if (strcmp(optarg, "lsce") && strcmp(optarg, "plscf"))
                return cli_usage(CMD, "--method %s: expected lsce or plscf", optarg);
            cfg.method = optarg;
            break;
        case O_WAVENUMBER: cfg.wavenumber = 1; break;
        case O_NO_WAVENUMBER: cfg.whole_set = 1; break;
        case O_BAND:
            if (cli_parse_range(optarg, &cfg.band_hz[0], &cfg.band_hz[1]) ||
                !(cfg.band_hz[0] >= 0) || !(cfg.band_hz[1] > cfg.band_hz[0]))
                return cli_usage(CMD, "--band %s: expected LO:HI in Hz with 0 <= LO < HI", optarg);
            break;
        case O_ORDER: {
            long v = strtol(optarg, &end, 10);
            if (*end || end == optarg || v < 2 || v > 2000)
                return cli_usage(CMD, "--order-max %s: expected an integer in 2..2000", optarg);
            cfg.order_max = (int)v;
            break;
        }
        case 'j': {
            long v = strtol(optarg, &end, 10);
            if (*end || end == optarg || v < 1 || v > 64)
                return cli_usage(CMD, "--threads %s: expected 1 to 64", optarg);
            cfg.n_threads = (int)v;
            break;
        }
        case 'q': quiet = 1; break;
        case 'h': usage(stdout); return 0;
        default: return cli_usage(CMD, "unknown option");
        }
    }
    if (optind != argc - 1)
        return cli_usage(CMD, "expected one campaign file");
    if (!cfg.out_dir)
        return cli_usage(CMD, "missing -o DIR");
    if (strcmp(cfg.out_dir, "-") == 0)
        return cli_usage(CMD, "-o needs a folder, not stdout");
    cfg.campaign_path = argv[optind];
    if (cfg.wavenumber && cfg.whole_set)
        return cli_usage(CMD, "--wavenumber and --no-wavenumber: choose one");
    if (!ema_plot_available()) {
        cli_error(CMD, "built without PLplot: the report's plots cannot be drawn");
        return EXIT_RUNTIME;
    }
    if (mkdir(cfg.out_dir, 0777) != 0 && errno != EEXIST) {
        cli_error(CMD, "%s: cannot create folder: %s", cfg.out_dir, strerror(errno));
        return EXIT_RUNTIME;
    }
    struct stat sb;
    if (stat(cfg.out_dir, &sb) != 0 || !S_ISDIR(sb.st_mode)) {
        cli_error(CMD, "%s: not a folder", cfg.out_dir);
        return EXIT_RUNTIME;
    }
    /* the plots are named by the library: their temporary files go on a signal too */
    cli_register_temp_dir(cfg.out_dir);
    char path[4200];
    for (size_t i = 0; i < sizeof STAGE_FILES / sizeof STAGE_FILES[0]; i++) {
        snprintf(path, sizeof path, "%s/%s", cfg.out_dir, STAGE_FILES[i]);
        cli_register_output(path);
        /* Files of an earlier run would not match this run's stages. */
        if (remove(path) != 0 && errno != ENOENT) {
            cli_error(CMD, "%s: cannot remove the earlier file: %s", path, strerror(errno));
            return EXIT_RUNTIME;
        }
    }
    if (remove_old_plots(cfg.out_dir) != 0)
        return EXIT_RUNTIME;
    prog pr = {cli_progress_enabled(quiet), now_s()};
    cfg.progress = on_progress;
    cfg.progress_ctx = &pr;
    ema_error err;
    ema_error_clear(&err);
    ema_report_log log;
    ema_status st = ema_report_run(&cfg, &log, &err);
    if (st) {
        if (pr.on)
            cli_progress_done();
        return cli_fail(CMD, &err);
    }
#ifdef EMA_HAVE_CMD_DIAGNOSE
    on_progress(&pr, "diagnose", 0.9);
    run_diagnose(cfg.out_dir, cfg.campaign_path, cfg.params_path, &log);
#else
    ema_report_log_add(&log, "diagnose", 0, "ema diagnose is not part of this build", NULL, 0);
#endif
    on_progress(&pr, "html", 0.95);
    double t0 = now_s();
    st = ema_report_write(cfg.out_dir, cfg.campaign_path, &log, &err);
    if (pr.on) {
        on_progress(&pr, "done", 1.0);
        cli_progress_done();
    }
    if (st)
        return cli_fail(CMD, &err);
    if (!quiet)
        printf("%s/index.html (page and plots %.1f s, total %.1f s)\n", cfg.out_dir,
               now_s() - t0, now_s() - pr.t0);
    return 0;
}
