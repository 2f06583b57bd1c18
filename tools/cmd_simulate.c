/* `ema simulate`: a virtual rim-fixed roving-hammer test of the tire model, written as a campaign
 * that `ema frf` reads. */
#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "ema/simulate.h"
#include "ema/tire.h"

static const char *cmd = "simulate";
static volatile sig_atomic_t interrupted;

static void on_interrupt(int sig)
{
    interrupted = sig;
}

static int poll_interrupt(void *user)
{
    (void)user;
    return interrupted != 0;
}

static void usage(FILE *out)
{
    fprintf(out,
            "Usage: ema simulate --params P.json -o DIR [OPTIONS]\n"
            "A virtual rim-fixed roving-hammer test of the tire model: the exact time responses of\n"
            "the model's modes to hammer pulses, recorded through an anti-aliased 24-bit acquisition\n"
            "with sensor noise, written as an ema-campaign-1 campaign: DIR/campaign.json,\n"
            "DIR/hits/T01.flac ... (one 4-channel recording per tread point: force, tread A = T01,\n"
            "sidewall D, rim R) and DIR/truth.json (the model's modes in the band, ema-modes-1).\n\n"
            "  --params P.json    tire parameters (ema-tire-1), required\n"
            "  -o, --output DIR   campaign folder (created if missing), required\n"
            "  --seed S           random seed (default 1): same seed, identical files\n"
            "  --snr-db X         channel RMS over noise RMS during the responses, dB (default 50;\n"
            "                     'inf' for none)\n"
            "  --hits K           hits per recording (default 3)\n"
            "  --double-hit-in K  recording K (1-based tread point) gets a double hit as its\n"
            "                     second hit (default none)\n"
            "  --overload-in K    recording K's second hit clips at full scale (default none)\n"
            "  --points P         tread points, a divisor of the segments (default 34)\n"
            "  --segments N       segments of the finite-difference model (default 102;\n"
            "                     3..1000000, 1000 for models without rotational symmetry)\n"
            "  --continuous       the continuous model's closed form per wavenumber (n up to\n"
            "                     segments / 2) instead of the finite differences\n"
            "  --pulse SHAPE      half-sine (default) or hann\n"
            "  --pulse-ms T       nominal contact time, ms (default 2)\n"
            "  --fs HZ            sample rate, Hz (default 2560)\n"
            "  --no-rim           leave out the rim channel (it records only sensor noise)\n"
            "  --effect NAME      extension of the tire model (docs/tire-model.md, Extensions),\n"
            "                     its parameters from the file's effect object or the defaults;\n"
            "                     with rim-flexibility the rim channel records the rim's motion\n"
            "  -q, --quiet        no progress line\n"
            "  --help             this text\n");
}

static int parse_size(const char *s, size_t lo, size_t hi, size_t *out)
{
    char *end;
    long long v = strtoll(s, &end, 10);
    if (end == s || *end || v < (long long)lo || v > (long long)hi)
        return -1;
    *out = (size_t)v;
    return 0;
}

static int parse_double(const char *s, double *out)
{
    char *end;
    double v = strtod(s, &end);
    if (end == s || *end)
        return -1;
    *out = v;
    return 0;
}

int cmd_simulate(int argc, char **argv)
{
    enum { O_PARAMS = 256, O_SEED, O_SNR, O_HITS, O_DOUBLE, O_OVER, O_POINTS, O_SEGMENTS,
           O_PULSE, O_PULSE_MS, O_FS, O_NO_RIM, O_HELP, O_EFFECT, O_CONT };
    static const struct option opts[] = {
        {"params", required_argument, NULL, O_PARAMS}, {"output", required_argument, NULL, 'o'},
        {"seed", required_argument, NULL, O_SEED},     {"snr-db", required_argument, NULL, O_SNR},
        {"hits", required_argument, NULL, O_HITS},
        {"double-hit-in", required_argument, NULL, O_DOUBLE},
        {"overload-in", required_argument, NULL, O_OVER},
        {"points", required_argument, NULL, O_POINTS},
        {"segments", required_argument, NULL, O_SEGMENTS},
        {"pulse", required_argument, NULL, O_PULSE},
        {"pulse-ms", required_argument, NULL, O_PULSE_MS},
        {"fs", required_argument, NULL, O_FS},         {"no-rim", no_argument, NULL, O_NO_RIM},         {"quiet", no_argument, NULL, 'q'},
        {"help", no_argument, NULL, O_HELP},           {"effect", required_argument, NULL, O_EFFECT},
        {"continuous", no_argument, NULL, O_CONT},
        {NULL, 0, NULL, 0}};
    const char *params_path = NULL, *out_dir = NULL, *effect = NULL;
    size_t points = 34, segments = 102, v;
    int quiet = 0, no_rim = 0;
    ema_tire_solver solver = EMA_TIRE_SOLVER_DFT;
    ema_simulate_config cfg;
    ema_simulate_config_default(&cfg);
    optind = 1;
    int c;
    while ((c = getopt_long(argc, argv, "o:q", opts, NULL)) != -1) {
        switch (c) {
        case O_PARAMS: params_path = optarg; break;
        case 'o': out_dir = optarg; break;
        case 'q': quiet = 1; break;
        case O_SEED:
            if (parse_size(optarg, 0, (size_t)1 << 62, &v))
                return cli_usage(cmd, "--seed '%s': expected an integer >= 0", optarg);
            cfg.seed = (uint64_t)v;
            break;
        case O_SNR:
            if (strcmp(optarg, "inf") == 0)
                cfg.snr_db = INFINITY;
            else if (parse_double(optarg, &cfg.snr_db) || !(cfg.snr_db > 0))
                return cli_usage(cmd, "--snr-db '%s': expected a number > 0 or 'inf'", optarg);
            break;
        case O_HITS:
            if (parse_size(optarg, 1, 64, &cfg.hits))
                return cli_usage(cmd, "--hits '%s': expected 1..64", optarg);
            break;
        case O_DOUBLE:
            if (parse_size(optarg, 1, 1000, &cfg.double_hit_in))
                return cli_usage(cmd, "--double-hit-in '%s': expected a recording number >= 1",
                                 optarg);
            break;
        case O_OVER:
            if (parse_size(optarg, 1, 1000, &cfg.overload_in))
                return cli_usage(cmd, "--overload-in '%s': expected a recording number >= 1",
                                 optarg);
            break;
        case O_POINTS:
            if (parse_size(optarg, 1, 256, &points))
                return cli_usage(cmd, "--points '%s': expected 1..256", optarg);
            break;
        case O_SEGMENTS:
            if (parse_size(optarg, 3, EMA_TIRE_MAX_SEGMENTS_DFT, &segments))
                return cli_usage(cmd, "--segments '%s': expected 3..%d", optarg,
                                 EMA_TIRE_MAX_SEGMENTS_DFT);
            break;
        case O_PULSE:
            if (strcmp(optarg, "half-sine") == 0)
                cfg.shape = EMA_SIMULATE_HALF_SINE;
            else if (strcmp(optarg, "hann") == 0)
                cfg.shape = EMA_SIMULATE_HANN;
            else
                return cli_usage(cmd, "--pulse '%s': expected half-sine or hann", optarg);
            break;
        case O_PULSE_MS:
            if (parse_double(optarg, &cfg.pulse_duration_s) || !(cfg.pulse_duration_s > 0))
                return cli_usage(cmd, "--pulse-ms '%s': expected a number > 0", optarg);
            cfg.pulse_duration_s *= 1e-3;
            break;
        case O_FS:
            if (parse_double(optarg, &cfg.fs_hz))
                return cli_usage(cmd, "--fs '%s': expected a number", optarg);
            break;
        case O_NO_RIM: no_rim = 1; break;
        case O_EFFECT: effect = optarg; break;
        case O_CONT: solver = EMA_TIRE_SOLVER_CONTINUOUS; break;
        case O_HELP: usage(stdout); return 0;
        default: return cli_usage(cmd, "unknown option");
        }
    }
    if (optind < argc)
        return cli_usage(cmd, "unexpected argument '%s'", argv[optind]);
    if (!params_path)
        return cli_usage(cmd, "--params P.json is required");
    if (!out_dir)
        return cli_usage(cmd, "-o DIR is required");
    if (segments % points != 0)
        return cli_usage(cmd, "--points %zu: expected a divisor of --segments %zu", points,
                         segments);
    if (cfg.double_hit_in > points || cfg.overload_in > points)
        return cli_usage(cmd, "--double-hit-in / --overload-in: expected 1..%zu (the tread points)",
                         points);

    ema_error err;
    ema_error_clear(&err);
    ema_tire_params p;
    if (ema_tire_params_read(params_path, &p, &err))
        return cli_fail(cmd, &err);
    if (effect && ema_tire_effect_parse(effect, &p.effect))
        return cli_usage(cmd, "--effect '%s': expected baseline, sidewall-distributed-mass, "
                         "sidewall-shear-coupling, rim-flexibility, tread-rotary-inertia, "
                         "tangential-stiffness, nonuniformity or sensor-mass", effect);
    ema_mode_set *set = NULL;
    if (ema_tire_modes(&p, (int)segments, solver, -1, &set, &err)) {
        cli_error(cmd, "%s: %s", params_path, ema_error_detail(&err));
        return EXIT_RUNTIME;
    }
    /* Rayleigh damping makes the highest modes overdamped (damping ratio >= 1), which the
     * oscillator responses cannot represent; above the Nyquist frequency they add only a
     * quasi-static response, negligible in the band, and are left out. */
    size_t kept = 0, dropped = 0;
    double f_drop = INFINITY;
    for (size_t k = 0; k < set->n_modes; k++) {
        ema_mode *md = &set->modes[k];
        if (md->damping_ratio >= 1 && md->frequency_hz > 0.5 * cfg.fs_hz) {
            free(md->shape);
            dropped++;
            f_drop = fmin(f_drop, md->frequency_hz);
            continue;
        }
        md->index = (int)kept + 1;
        set->modes[kept++] = *md;
    }
    set->n_modes = kept;
    if (dropped && !quiet)
        fprintf(stderr, "ema %s: %zu overdamped modes (%.0f Hz and above, beyond the Nyquist "
                "frequency) left out\n", cmd, dropped, f_drop);
    /* the layout: tread points T01.., sidewall D and rim R at 0 degrees */
    size_t n_pts = points + 2;
    ema_point *pts = calloc(n_pts, sizeof *pts);
    int *node = calloc(n_pts, sizeof *node), *set_node = calloc(n_pts, sizeof *set_node);
    int *exc = calloc(points, sizeof *exc);
    if (!pts || !node || !set_node || !exc) {
        cli_error(cmd, "out of memory");
        return EXIT_RUNTIME;
    }
    size_t stride = segments / points;
    for (size_t k = 0; k < points; k++) {
        pts[k].node = (int)k + 1;
        snprintf(pts[k].label, sizeof pts[k].label, "T%02zu", k + 1);
        snprintf(pts[k].part, sizeof pts[k].part, "tread");
        pts[k].angle_deg = 360.0 * (double)k / (double)points;
        pts[k].direction = EMA_DIR_RADIAL;
        node[k] = (int)k + 1;
        set_node[k] = EMA_TIRE_TREAD_NODE0 + (int)(k * stride);
        exc[k] = (int)k + 1;
    }
    pts[points] = (ema_point){101, "D", "sidewall", 0.0, EMA_DIR_RADIAL};
    pts[points + 1] = (ema_point){201, "R", "rim", 0.0, EMA_DIR_RADIAL};
    node[points] = 101, set_node[points] = ema_tire_sidewall_node0((int)segments);
    node[points + 1] = 201, set_node[points + 1] = 0; /* the rim is fixed */
    if (ema_tire_effect_rim_moves(&p))
        set_node[points + 1] = ema_tire_rim_node((int)segments); /* unless flexibly mounted */
    const int resp[3] = {1, 101, 201};
    ema_simulate_layout layout = {n_pts, pts, no_rim ? 2 : 3, resp, points, exc};

    int rc = EXIT_RUNTIME;
    ema_simulate_model *model = NULL;
    ema_simulate_campaign *camp = NULL;
    ema_mode_set *truth = NULL;
    if (ema_simulate_model_from_modes(set, n_pts, node, set_node, &model, &err))
        goto fail;
    int progress = cli_progress_enabled(quiet);
    if (progress)
        cli_progress(cmd, "simulating %zu recordings of %zu hits", points, cfg.hits);
    if (ema_simulate_run(model, &layout, &cfg, &camp, &err))
        goto fail;
    snprintf(camp->name, sizeof camp->name, "GL073A virtual rim-fixed hammer test");

    /* truth: the model's modes in the band that the response channels see (the sin(n theta)
     * member of a doublet has a node at 0 degrees, where A and D are) */
    size_t n_true = 0;
    for (size_t r = 0; r < model->n_modes; r++) {
        double f = model->frequency_hz[r], amax = 0, aresp = 0;
        for (size_t j = 0; j < n_pts; j++)
            amax = fmax(amax, fabs(model->shape[j + r * n_pts]));
        aresp = fmax(fabs(model->shape[0 + r * n_pts]), fabs(model->shape[points + r * n_pts]));
        if (f >= cfg.band_hz[0] && f <= cfg.band_hz[1] && aresp > 1e-6 * amax)
            n_true++;
    }
    if (ema_mode_set_alloc(&truth, n_true, n_pts, &err))
        goto fail;
    snprintf(truth->method, sizeof truth->method, "tire-model");
    snprintf(truth->frf_type, sizeof truth->frf_type, "accelerance");
    snprintf(truth->scaling, sizeof truth->scaling, "mass-normalised");
    truth->band_hz[0] = cfg.band_hz[0];
    truth->band_hz[1] = cfg.band_hz[1];
    for (size_t j = 0; j < n_pts; j++) {
        truth->dof_node[j] = node[j];
        truth->dof_dir[j] = EMA_DIR_RADIAL;
    }
    if (ema_mode_set_set_points(truth, pts, n_pts, &err))
        goto fail;
    for (size_t r = 0, t = 0; r < model->n_modes; r++) {
        double f = model->frequency_hz[r], amax = 0, aresp = 0;
        for (size_t j = 0; j < n_pts; j++)
            amax = fmax(amax, fabs(model->shape[j + r * n_pts]));
        aresp = fmax(fabs(model->shape[0 + r * n_pts]), fabs(model->shape[points + r * n_pts]));
        if (!(f >= cfg.band_hz[0] && f <= cfg.band_hz[1] && aresp > 1e-6 * amax))
            continue;
        ema_mode *md = &truth->modes[t];
        md->index = (int)t + 1;
        md->frequency_hz = f;
        md->damping_ratio = model->damping_ratio[r];
        snprintf(md->family, sizeof md->family, "%s", set->modes[r].family);
        md->n = set->modes[r].n;
        for (size_t j = 0; j < n_pts; j++)
            md->shape[j] = model->shape[j + r * n_pts];
        t++;
    }

    struct sigaction sa, old_int, old_term;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_interrupt;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
    if (progress)
        cli_progress(cmd, "writing %s", out_dir);
    ema_status st = ema_simulate_write(camp, out_dir, truth, poll_interrupt, NULL, &err);
    sigaction(SIGINT, &old_int, NULL);
    sigaction(SIGTERM, &old_term, NULL);
    if (progress)
        cli_progress_done();
    if (interrupted) {
        signal(interrupted, SIG_DFL);
        raise(interrupted);
    }
    if (st)
        goto fail;
    rc = 0;
    goto done;
fail:
    cli_fail(cmd, &err);
done:
    ema_mode_set_free(truth);
    ema_simulate_campaign_free(camp);
    ema_simulate_model_free(model);
    ema_mode_set_free(set);
    free(pts), free(node), free(set_node), free(exc);
    return rc;
}
