/* `ema tire`: the in-plane tire model. predict (modes), frf (transfer functions), params (the
 * default parameter file) and fit (identification, in cmd_tire_fit.c). */
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "ema/uff.h"


static void usage_main(FILE *out)
{
    fprintf(out,
            "Usage: ema tire COMMAND [OPTIONS]\n"
            "The in-plane rigid-elastic-coupled tire model (tread beam, sidewall springs and "
            "masses, rim fixed).\n\n"
            "Commands:\n"
            "  predict   natural frequencies, damping and mass-normalised shapes (ema-modes-1)\n"
            "  frf       tread-tread and tread-sidewall transfer functions (UFF 58)\n"
            "  fit       identify the structural parameters from measured modal frequencies\n"
            "  params    write the default GL073A 16.00R20 parameter file (ema-tire-1)\n\n"
            "'ema tire COMMAND --help' documents each command.\n");
}

static int parse_int(const char *s, int *out)
{
    char *end;
    long v = strtol(s, &end, 10);
    if (end == s || *end || v < -1000000000L || v > 1000000000L)
        return -1;
    *out = (int)v;
    return 0;
}

/* --effect NAME: switch the extension on (its parameters from the file, else the defaults) */
static int apply_effect(const char *cmd, const char *name, ema_tire_params *p)
{
    if (!name)
        return 0;
    ema_tire_effect e;
    if (ema_tire_effect_parse(name, &e))
        return cli_usage(cmd, "--effect '%s': expected baseline, sidewall-distributed-mass, "
                         "sidewall-shear-coupling, rim-flexibility, tread-rotary-inertia, "
                         "tangential-stiffness, nonuniformity or sensor-mass", name);
    p->effect = e;
    return 0;
}

static int load_params(const char *cmd, const char *path, ema_tire_params *p)
{
    ema_error err;
    if (!path) {
        ema_tire_params_default(p);
        return 0;
    }
    if (ema_tire_params_read(path, p, &err) != EMA_OK)
        return cli_fail(cmd, &err);
    return 0;
}

/* A model of these parameters failed: name them (the file, or the defaults). Returns
 * EXIT_RUNTIME. */
static int model_fail(const char *cmd, const char *params, const ema_error *err)
{
    cli_error(cmd, "%s: %s", params ? params : "default parameters", ema_error_detail(err));
    return EXIT_RUNTIME;
}

/* ---- predict ---- */

static void usage_predict(FILE *out)
{
    fprintf(out,
            "Usage: ema tire predict [--params P.json] [--n-segments N] [--max-n K]\n"
            "                        [--continuous | --dense] [-o MODES.json] [-q]\n"
            "Modes of the finite-difference model (N segments, per-harmonic DFT solution by\n"
            "default) or of the continuous model, sorted by frequency; prints a table.\n\n"
            "  --params P.json   ema-tire-1 parameters (default: the GL073A 16.00R20 values)\n"
            "  --n-segments N    segments around the circumference (default 100): 3..1000000\n"
            "                    for the DFT and continuous paths, 3..1000 for --dense\n"
            "  --max-n K         highest wavenumber, <= N/2 (default 10)\n"
            "  --continuous      closed form of the continuous model, sampled at the N nodes\n"
            "  --dft             per-harmonic solution of the FD model (the default)\n"
            "  --dense           assemble and solve the 2N x 2N eigenproblem (LAPACK dsyevr)\n"
            "  --effect NAME     extension of the model (docs/tire-model.md, Extensions), its\n"
            "                    parameters from the file's effect object or the defaults\n"
            "  -o, --output F    write the modes as ema-modes-1 JSON ('-' = stdout)\n"
            "  -q, --quiet       no table\n"
            "  -h, --help        this text\n"
            "Shapes are radial displacements, mass-normalised (phi^T M phi = 1, M in kg); tread\n"
            "segment i is node 1 + i, sidewall mass i node 1001 + i (above 1000 segments\n"
            "10^d + 1 + i, 10^d > N), at 360 i / N degrees.\n"
            "A parameter file that records the model it was identified with (its \"model\"\n"
            "object, written by ema tire fit) is predicted with that model unless --n-segments,\n"
            "--continuous, --dft or --dense say otherwise.\n");
}

/* One row of the frequency table of the paper's model, from the per-harmonic closed forms. */
typedef struct {
    double f_hz;
    int family, n, members;
} freq_row;

static int cmp_row(const void *a, const void *b)
{
    const freq_row *x = a, *y = b;
    if (x->f_hz != y->f_hz)
        return x->f_hz < y->f_hz ? -1 : 1;
    if (x->n != y->n)
        return x->n < y->n ? -1 : 1;
    return x->family - y->family;
}

/* The table of the paper's model without shapes (any N of the per-harmonic paths). */
static int print_frequencies(FILE *t, const char *cmd, const char *params,
                             const ema_tire_params *p, int N, ema_tire_solver solver, int max_n,
                             const char *origin)
{
    freq_row *rows = calloc(2 * (size_t)(max_n + 1), sizeof *rows);
    if (!rows) {
        cli_error(cmd, "out of memory");
        return EXIT_RUNTIME;
    }
    ema_error err;
    size_t k = 0;
    for (int n = 0; n <= max_n; n++) {
        double f[2];
        ema_status st = solver == EMA_TIRE_SOLVER_CONTINUOUS
                            ? ema_tire_continuous(p, n, f, NULL, &err)
                            : ema_tire_fd_harmonic(p, N, n, f, NULL, &err);
        if (st) {
            free(rows);
            return model_fail(cmd, params, &err);
        }
        for (int fam = 0; fam < 2; fam++)
            rows[k++] = (freq_row){f[fam], fam, n, (n == 0 || 2 * n == N) ? 1 : 2};
    }
    qsort(rows, k, sizeof *rows, cmp_row);
    size_t n_modes = 0;
    for (size_t j = 0; j < k; j++)
        n_modes += (size_t)rows[j].members;
    fprintf(t, "# %s model, %s = %d%s, %zu modes (doublets listed once)\n",
            solver == EMA_TIRE_SOLVER_CONTINUOUS ? "continuous" : "finite-difference (DFT)",
            solver == EMA_TIRE_SOLVER_CONTINUOUS ? "shapes sampled at N" : "N", N, origin,
            n_modes);
    fprintf(t, "%-5s %-19s %3s %13s %11s\n", "mode", "family", "n", "frequency_hz",
            "damping_pct");
    int index = 1;
    for (size_t j = 0; j < k; j++) {
        fprintf(t, "%-5d %-19s %3d %13.3f %11.3f\n", index,
                rows[j].family ? "opposite-direction" : "same-direction", rows[j].n,
                rows[j].f_hz,
                100.0 * ema_tire_damping_ratio(p, rows[j].family, rows[j].n, rows[j].f_hz));
        index += rows[j].members;
    }
    free(rows);
    return 0;
}

static int cmd_predict(int argc, char **argv)
{
    const char *cmd = "tire predict";
    static const struct option opts[] = {
        {"params", required_argument, 0, 'p'}, {"n-segments", required_argument, 0, 'N'},
        {"max-n", required_argument, 0, 'k'},  {"continuous", no_argument, 0, 'c'},
        {"dense", no_argument, 0, 'd'},        {"output", required_argument, 0, 'o'},
        {"quiet", no_argument, 0, 'q'},        {"help", no_argument, 0, 'h'},
        {"effect", required_argument, 0, 'E'}, {"dft", no_argument, 0, 'F'},
        {0, 0, 0, 0}};
    const char *params = NULL, *output = NULL, *effect = NULL;
    int N = 100, max_n = 10, quiet = 0, n_given = 0, solver_given = 0;
    ema_tire_solver solver = EMA_TIRE_SOLVER_DFT;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:qh", opts, NULL)) != -1) {
        switch (c) {
        case 'p': params = optarg; break;
        case 'N':
            if (parse_int(optarg, &N))
                return cli_usage(cmd, "--n-segments '%s': expected an integer", optarg);
            n_given = 1;
            break;
        case 'k':
            if (parse_int(optarg, &max_n))
                return cli_usage(cmd, "--max-n '%s': expected an integer", optarg);
            break;
        case 'c': solver = EMA_TIRE_SOLVER_CONTINUOUS, solver_given = 1; break;
        case 'F': solver = EMA_TIRE_SOLVER_DFT, solver_given = 1; break;
        case 'd': solver = EMA_TIRE_SOLVER_DENSE, solver_given = 1; break;
        case 'E': effect = optarg; break;
        case 'o': output = optarg; break;
        case 'q': quiet = 1; break;
        case 'h': usage_predict(stdout); return 0;
        default: return cli_usage(cmd, "unknown option");
        }
    }
    if (optind < argc)
        return cli_usage(cmd, "unexpected argument '%s'", argv[optind]);
    ema_tire_params p;
    int rc = load_params(cmd, params, &p);
    if (rc || (rc = apply_effect(cmd, effect, &p)))
        return rc;
    /* the model the parameters were identified with, unless the command line says otherwise */
    char origin[64] = "";
    if (p.has_model && !n_given && !solver_given) {
        solver = p.model_solver;
        if (solver != EMA_TIRE_SOLVER_CONTINUOUS)
            N = p.model_segments;
        snprintf(origin, sizeof origin, " (the model of %s)", params ? params : "the file");
    }
    if (N < 3 || N > ema_tire_max_segments(solver))
        return cli_usage(cmd, "--n-segments %d: expected 3..%d for the %s path", N,
                         ema_tire_max_segments(solver), ema_tire_solver_name(solver));
    if (max_n < 0 || max_n > N / 2)
        return cli_usage(cmd, "--max-n %d: expected 0..N/2 = %d", max_n, N / 2);
    if (!output && p.effect == EMA_TIRE_EFFECT_NONE && solver != EMA_TIRE_SOLVER_DENSE)
        return quiet ? 0 : print_frequencies(stdout, cmd, params, &p, N, solver, max_n, origin);
    ema_error err;
    ema_mode_set *ms;
    if (ema_tire_modes(&p, N, solver, max_n, &ms, &err) != EMA_OK)
        return model_fail(cmd, params, &err);
    if (output) {
        cli_register_output(output);
        if (ema_modes_write(output, ms, &err) != EMA_OK) {
            ema_mode_set_free(ms);
            return cli_fail(cmd, &err);
        }
    }
    if (!quiet) {
        FILE *t = output && strcmp(output, "-") == 0 ? stderr : stdout;
        fprintf(t, "# %s model, %s = %d%s, %zu modes (doublets listed once)\n",
                solver == EMA_TIRE_SOLVER_CONTINUOUS ? "continuous"
                : solver == EMA_TIRE_SOLVER_DENSE    ? "finite-difference (dense)"
                                                     : "finite-difference (DFT)",
                solver == EMA_TIRE_SOLVER_CONTINUOUS ? "shapes sampled at N" : "N", N, origin,
                ms->n_modes);
        fprintf(t, "%-5s %-19s %3s %13s %11s\n", "mode", "family", "n", "frequency_hz",
                "damping_pct");
        for (size_t j = 0; j < ms->n_modes; j++) {
            const ema_mode *m = &ms->modes[j];
            if (j > 0 && m->n == ms->modes[j - 1].n && m->n > 0 &&
                strcmp(m->family, ms->modes[j - 1].family) == 0)
                continue;
            fprintf(t, "%-5d %-19s %3d %13.3f %11.3f\n", m->index, m->family, m->n,
                    m->frequency_hz, 100.0 * m->damping_ratio);
        }
    }
    ema_mode_set_free(ms);
    return 0;
}

/* ---- frf ---- */

static void usage_frf(FILE *out)
{
    fprintf(out,
            "Usage: ema tire frf [--params P.json] [--n-segments N] --excite DEG[,DEG...]\n"
            "                    --respond DEG[:sidewall][,...] [--band LO:HI] [--df HZ]\n"
            "                    [--type accelerance|mobility|receptance] [--direct] [--binary]\n"
            "                    -o FRF.uff\n"
            "Transfer functions of the finite-difference model for 1 N radial point forces on\n"
            "the tread: every excitation with every response (tread, or sidewall with\n"
            ":sidewall). Angles in degrees map to the nearest segment.\n\n"
            "  --params P.json   ema-tire-1 parameters (default: the GL073A 16.00R20 values)\n"
            "  --n-segments N    segments (default 100): 3..1000 for --direct and non-uniform\n"
            "                    models, above for modal superposition as memory allows\n"
            "  --excite LIST     excitation angles on the tread, degrees (repeatable)\n"
            "  --respond LIST    response angles, DEG or DEG:sidewall (repeatable)\n"
            "  --band LO:HI      frequency band, Hz (default 0:400)\n"
            "  --df HZ           line spacing, Hz (default 0.25)\n"
            "  --type T          accelerance ((m/s^2)/N, default), mobility ((m/s)/N) or\n"
            "                    receptance (m/N)\n"
            "  --direct          solve (K + i w C - w^2 M) x = f per line instead of modal\n"
            "                    superposition (slower, same result)\n"
            "  --binary          write UFF 58b instead of ASCII 58\n"
            "  --effect NAME     extension of the model (docs/tire-model.md, Extensions)\n"
            "  -o, --output F    output UFF file\n"
            "  -h, --help        this text\n");
}

#define MAX_POINTS 64

static int add_respond(const char *cmd, const char *s, double *deg, int *side, size_t *n)
{
    char buf[1024];
    snprintf(buf, sizeof buf, "%s", s);
    for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
        if (*n >= MAX_POINTS)
            return cli_usage(cmd, "--respond: at most %d responses", MAX_POINTS);
        char *colon = strchr(tok, ':');
        int sw = 0;
        if (colon) {
            *colon = 0;
            if (strcmp(colon + 1, "sidewall") == 0)
                sw = 1;
            else if (strcmp(colon + 1, "tread") != 0)
                return cli_usage(cmd, "--respond '%s': expected DEG, DEG:tread or DEG:sidewall",
                                 s);
        }
        if (cli_parse_double(tok, &deg[*n]))
            return cli_usage(cmd, "--respond '%s': '%s' is not an angle in degrees", s, tok);
        side[(*n)++] = sw;
    }
    return 0;
}

static int cmd_frf_tire(int argc, char **argv)
{
    const char *cmd = "tire frf";
    static const struct option opts[] = {
        {"params", required_argument, 0, 'p'}, {"n-segments", required_argument, 0, 'N'},
        {"excite", required_argument, 0, 'e'}, {"respond", required_argument, 0, 'r'},
        {"band", required_argument, 0, 'b'},   {"df", required_argument, 0, 'f'},
        {"type", required_argument, 0, 't'},   {"direct", no_argument, 0, 'D'},
        {"binary", no_argument, 0, 'B'},       {"output", required_argument, 0, 'o'},
        {"quiet", no_argument, 0, 'q'},        {"help", no_argument, 0, 'h'},
        {"effect", required_argument, 0, 'E'}, {0, 0, 0, 0}};
    const char *params = NULL, *output = NULL, *effect = NULL;
    int N = 100, binary = 0;
    double lo = 0.0, hi = 400.0, df = 0.25;
    double ex[MAX_POINTS], rs[MAX_POINTS];
    int side[MAX_POINTS];
    size_t n_ex = 0, n_rs = 0;
    ema_tire_frf_config cfg;
    ema_tire_frf_config_default(&cfg);
    int c, rc;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:qh", opts, NULL)) != -1) {
        switch (c) {
        case 'p': params = optarg; break;
        case 'N':
            if (parse_int(optarg, &N))
                return cli_usage(cmd, "--n-segments '%s': expected an integer", optarg);
            break;
        case 'e': {
            int k = cli_parse_list(optarg, ex + n_ex, MAX_POINTS - (int)n_ex);
            if (k <= 0)
                return cli_usage(cmd, "--excite '%s': expected angles in degrees, DEG[,DEG...]",
                                 optarg);
            n_ex += (size_t)k;
            break;
        }
        case 'r':
            if ((rc = add_respond(cmd, optarg, rs, side, &n_rs)))
                return rc;
            break;
        case 'b':
            if (cli_parse_range(optarg, &lo, &hi) || !(lo >= 0) || !(hi > lo))
                return cli_usage(cmd, "--band '%s': expected LO:HI with 0 <= LO < HI, Hz",
                                 optarg);
            break;
        case 'f':
            if (cli_parse_double(optarg, &df) || !(df > 0))
                return cli_usage(cmd, "--df '%s': expected a line spacing > 0, Hz", optarg);
            break;
        case 't':
            if (ema_frf_type_parse(optarg, &cfg.type))
                return cli_usage(cmd, "--type '%s': expected accelerance, mobility or receptance",
                                 optarg);
            break;
        case 'D': cfg.method = EMA_TIRE_FRF_DIRECT; break;
        case 'B': binary = 1; break;
        case 'E': effect = optarg; break;
        case 'o': output = optarg; break;
        case 'q': break;
        case 'h': usage_frf(stdout); return 0;
        default: return cli_usage(cmd, "unknown option");
        }
    }
    if (optind < argc)
        return cli_usage(cmd, "unexpected argument '%s'", argv[optind]);
    if (!n_ex)
        return cli_usage(cmd, "--excite is required");
    if (!n_rs)
        return cli_usage(cmd, "--respond is required");
    if (!output)
        return cli_usage(cmd, "-o FRF.uff is required");
    if (N < 3 || N > EMA_TIRE_MAX_SEGMENTS_DFT)
        return cli_usage(cmd, "--n-segments %d: expected 3..%d", N, EMA_TIRE_MAX_SEGMENTS_DFT);
    double nf = floor((hi - lo) / df + 1e-9) + 1.0;
    if (nf > 1e7)
        return cli_usage(cmd, "--band / --df: %.0f lines, expected at most 10^7", nf);
    ema_tire_params p;
    if ((rc = load_params(cmd, params, &p)) || (rc = apply_effect(cmd, effect, &p)))
        return rc;
    cfg.n_excite = n_ex;
    cfg.excite_deg = ex;
    cfg.n_resp = n_rs;
    cfg.resp_deg = rs;
    cfg.resp_sidewall = side;
    cfg.f0_hz = lo;
    cfg.df_hz = df;
    cfg.n_freq = (size_t)nf;
    ema_error err;
    ema_tire_fd *fd;
    if (ema_tire_fd_alloc(&p, N, &fd, &err) != EMA_OK)
        return model_fail(cmd, params, &err);
    ema_frf_set *set;
    ema_status st = ema_tire_frf(fd, &cfg, &set, &err);
    ema_tire_fd_free(fd);
    if (st != EMA_OK)
        return model_fail(cmd, params, &err);
    cli_register_output(output);
    st = ema_uff_write_frf_set(output, set, binary, &err);
    ema_frf_set_free(set);
    if (st != EMA_OK)
        return cli_fail(cmd, &err);
    return 0;
}

/* ---- params ---- */

static void usage_params(FILE *out)
{
    fprintf(out,
            "Usage: ema tire params [--default | --params P.json] -o P.json\n"
            "Write an ema-tire-1 parameter file: the default GL073A 16.00R20 values (790 kPa),\n"
            "or a checked, normalised copy of P.json.\n\n"
            "  --default         the default values (the default)\n"
            "  --params P.json   read and re-write this file\n"
            "  -o, --output F    output file ('-' = stdout)\n"
            "  -h, --help        this text\n");
}

static int cmd_params(int argc, char **argv)
{
    const char *cmd = "tire params";
    static const struct option opts[] = {
        {"default", no_argument, 0, 'd'}, {"params", required_argument, 0, 'p'},
        {"output", required_argument, 0, 'o'}, {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    const char *params = NULL, *output = NULL;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:h", opts, NULL)) != -1) {
        switch (c) {
        case 'd': params = NULL; break;
        case 'p': params = optarg; break;
        case 'o': output = optarg; break;
        case 'h': usage_params(stdout); return 0;
        default: return cli_usage(cmd, "unknown option");
        }
    }
    if (optind < argc)
        return cli_usage(cmd, "unexpected argument '%s'", argv[optind]);
    if (!output)
        return cli_usage(cmd, "-o P.json is required");
    ema_tire_params p;
    int rc = load_params(cmd, params, &p);
    if (rc)
        return rc;
    ema_error err;
    cli_register_output(output);
    if (ema_tire_params_write(output, &p, &err) != EMA_OK)
        return cli_fail(cmd, &err);
    return 0;
}

int cmd_tire(int argc, char **argv)
{
    if (argc < 2) {
        usage_main(stderr);
        return EXIT_USAGE;
    }
    const char *sub = argv[1];
    if (strcmp(sub, "--help") == 0 || strcmp(sub, "-h") == 0) {
        usage_main(stdout);
        return 0;
    }
    if (strcmp(sub, "predict") == 0)
        return cmd_predict(argc - 1, argv + 1);
    if (strcmp(sub, "frf") == 0)
        return cmd_frf_tire(argc - 1, argv + 1);
    if (strcmp(sub, "params") == 0)
        return cmd_params(argc - 1, argv + 1);
    if (strcmp(sub, "fit") == 0) {
#ifdef EMA_HAVE_CMD_TIRE_FIT
        return cmd_tire_fit(argc - 1, argv + 1);
#else
        cli_error("tire", "fit: not available in this build (identification is not compiled in)");
        return EXIT_RUNTIME;
#endif
    }
    return cli_usage("tire", "'%s' is not a tire command (predict, frf, fit, params)", sub);
}
