/* `ema tire fit`: identify the tire model's stiffnesses from measured modal frequencies (genetic
 * algorithm, then Levenberg-Marquardt), predict every measured mode and write ema-tire-1. */
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

#define CMD "tire fit"

static void usage(FILE *out)
{
    fprintf(out,
            "Usage: ema tire fit --measured FILE [--use 3-6] [--method ga|ga+lm|lm] [--seed S]\n"
            "                    [--params START.json] [--history H.csv] [--free LIST]\n"
            "                    [--search-factor F] [--population N] [--generations G]\n"
            "                    [-q] -o P.json\n"
            "Identify the stiffnesses of the in-plane tire model from measured natural\n"
            "frequencies, predict every measured mode and write the identified parameters.\n\n"
            "  --measured FILE     CSV table (family,sections,frequency_hz[,order,damping_pct])\n"
            "                      or an ema-modes-1 file (family and n classified from the\n"
            "                      shapes: tread DFT over angle, sidewall phase)\n"
            "  --use LO-HI         fit the modes of both families with LO <= n <= HI, predict\n"
            "                      the others (default 3-6: the paper's procedure)\n"
            "  --method M          ga, ga+lm (default) or lm (from the start parameters)\n"
            "  --seed S            seed of the genetic algorithm (default 1); equal seeds give\n"
            "                      equal results\n"
            "  --params START.json ema-tire-1 start: fixed parameters (masses, geometry) and the\n"
            "                      centre of the search box (default: GL073A 16.00R20 values)\n"
            "  --history H.csv     best and mean objective per generation\n"
            "  --free LIST         identified parameters among EI,T,k1,k2,m_t,m_s (default\n"
            "                      EI,T,k1,k2: masses fixed, frequencies fix only ratios)\n"
            "  --search-factor F   search box start/F .. start*F, log-scaled (default 100)\n"
            "  --population N      individuals (default 20)\n"
            "  --generations G     generations (default 300)\n"
            "  -o, --output P.json identified parameters, ema-tire-1 ('-' = stdout; the table\n"
            "                      then goes to stderr); with measured damping the file carries\n"
            "                      modal damping ratios per (family, n)\n"
            "  -q, --quiet         no table\n"
            "  -h, --help          this text\n"
            "Objective: sum over the fitted modes of ((f_model - f_measured) / f_measured)^2.\n"
            "Standard errors: sigma^2 (J^T J)^-1, sigma^2 = RSS / (m - p), J the Jacobian of the\n"
            "relative errors with respect to the log-parameters.\n");
}

static int parse_use(const char *s, int *lo, int *hi)
{
    char *end;
    errno = 0;
    long a = strtol(s, &end, 10);
    if (end == s || errno)
        return -1;
    long b = a;
    if (*end == '-' || *end == ':') {
        const char *t = end + 1;
        b = strtol(t, &end, 10);
        if (end == t || errno)
            return -1;
    }
    if (*end || a < 0 || b < a || b > EMA_TIRE_MAX_N)
        return -1;
    *lo = (int)a;
    *hi = (int)b;
    return 0;
}

static int parse_free(const char *s, unsigned *mask)
{
    char buf[256];
    if (strlen(s) >= sizeof buf)
        return -1;
    strcpy(buf, s);
    unsigned m = 0;
    for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
        int id;
        if (ema_tire_fit_param_parse(tok, &id) != 0)
            return -1;
        m |= 1u << id;
    }
    if (!m)
        return -1;
    *mask = m;
    return 0;
}

static int parse_pos_int(const char *s, int lo, int hi, int *out)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || *end || errno || v < lo || v > hi)
        return -1;
    *out = (int)v;
    return 0;
}

static const char *method_name(ema_tire_fit_method m)
{
    return m == EMA_TIRE_FIT_METHOD_GA ? "ga" : m == EMA_TIRE_FIT_METHOD_LM ? "lm" : "ga+lm";
}

static void print_table(FILE *out, const ema_tire_measured *meas, const ema_tire_fit_config *cfg,
                        const ema_tire_fit_result *r)
{
    fprintf(out, "identified from %zu modes (n = %d..%d, both families), method %s", r->n_used,
            cfg->use_n_min, cfg->use_n_max, method_name(cfg->method));
    if (cfg->method != EMA_TIRE_FIT_METHOD_LM)
        fprintf(out, ", seed %" PRIu64 ", %d x %d", cfg->ga.seed, cfg->ga.population,
                cfg->ga.generations);
    fprintf(out, "\nobjective (sum of squared relative errors):");
    if (isfinite(r->objective_ga))
        fprintf(out, " GA %.4g,", r->objective_ga);
    fprintf(out, " final %.4g (rms %.3f %% over the fitted modes)\n", r->objective,
            100.0 * sqrt(r->objective / (double)r->n_used));
    fprintf(out, "Jacobian condition number %.3g, %d refinement steps\n\n", r->condition_number,
            r->lm_iterations);
    fprintf(out, "%-4s %-8s %14s %14s %9s\n", "par", "unit", "value", "std_error", "rel_%");
    for (int j = 0; j < r->n_free; j++) {
        int id = r->free_id[j];
        fprintf(out, "%-4s %-8s %14.6g %14.4g %9.2f%s\n", ema_tire_fit_param_name(id),
                ema_tire_fit_param_unit(id), r->value[j], r->std_error[j],
                100.0 * r->rel_std_error[j],
                r->at_bound[j] ? "  at a bound of the search box: not identified" : "");
    }
    double pbr = r->params.pressure_pa * r->params.section_width_m * r->params.belt_radius_m;
    fprintf(out, "(p b R with the section width: %.6g N)\n\n", pbr);
    fprintf(out, "%-5s %-18s %3s %12s %12s %8s %9s %s\n", "order", "family", "n",
            "measured_hz", "predicted_hz", "+-std_hz", "error_%", "fitted");
    int n_over = 0, n_cmp = 0;
    double worst = 0.0;
    size_t iw = 0;
    for (size_t i = 0; i < meas->n_modes; i++) {
        const ema_tire_measured_mode *m = &meas->modes[i];
        double e = r->error_pct[i];
        fprintf(out, "%-5d %-18s %3d %12.3f %12.3f %8.3f %9.2f %s\n", m->order,
                ema_tire_family_name(m->family), m->n, m->frequency_hz, r->predicted_hz[i],
                r->predicted_std_hz[i], e, r->used[i] ? "yes" : "");
        if (isfinite(e)) {
            n_cmp++;
            if (fabs(e) > 5.0)
                n_over++;
            if (fabs(e) > fabs(worst)) {
                worst = e;
                iw = i;
            }
        }
    }
    fprintf(out, "\n%d of %d modes outside +-5 %%", n_over, n_cmp);
    if (n_cmp)
        fprintf(out, "; largest error %+.2f %% (%s n = %d)", worst,
                ema_tire_family_name(meas->modes[iw].family), meas->modes[iw].n);
    fputc('\n', out);
}

int cmd_tire_fit(int argc, char **argv)
{
    static const struct option opts[] = {
        {"measured", required_argument, NULL, 'm'},
        {"use", required_argument, NULL, 'u'},
        {"method", required_argument, NULL, 'M'},
        {"seed", required_argument, NULL, 's'},
        {"params", required_argument, NULL, 'p'},
        {"history", required_argument, NULL, 'H'},
        {"free", required_argument, NULL, 'f'},
        {"search-factor", required_argument, NULL, 'F'},
        {"population", required_argument, NULL, 'P'},
        {"generations", required_argument, NULL, 'G'},
        {"output", required_argument, NULL, 'o'},
        {"quiet", no_argument, NULL, 'q'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *measured = NULL, *start_path = NULL, *history = NULL, *output = NULL;
    int quiet = 0;
    ema_tire_fit_config cfg = ema_tire_fit_config_default();
    optind = 1;
    int c;
    while ((c = getopt_long(argc, argv, "o:qh", opts, NULL)) != -1) {
        switch (c) {
        case 'm': measured = optarg; break;
        case 'u':
            if (parse_use(optarg, &cfg.use_n_min, &cfg.use_n_max) != 0)
                return cli_usage(CMD, "--use '%s': expected LO-HI with 0 <= LO <= HI <= %d",
                                 optarg, EMA_TIRE_MAX_N);
            break;
        case 'M':
            if (strcmp(optarg, "ga") == 0)
                cfg.method = EMA_TIRE_FIT_METHOD_GA;
            else if (strcmp(optarg, "ga+lm") == 0)
                cfg.method = EMA_TIRE_FIT_METHOD_GA_LM;
            else if (strcmp(optarg, "lm") == 0)
                cfg.method = EMA_TIRE_FIT_METHOD_LM;
            else
                return cli_usage(CMD, "--method '%s': expected ga, ga+lm or lm", optarg);
            break;
        case 's': {
            char *end;
            errno = 0;
            unsigned long long v = strtoull(optarg, &end, 10);
            if (end == optarg || *end || errno || optarg[0] == '-')
                return cli_usage(CMD, "--seed '%s': expected a non-negative integer", optarg);
            cfg.ga.seed = (uint64_t)v;
            break;
        }
        case 'p': start_path = optarg; break;
        case 'H': history = optarg; break;
        case 'f':
            if (parse_free(optarg, &cfg.free_mask) != 0)
                return cli_usage(CMD, "--free '%s': expected a list of EI, T, k1, k2, m_t, m_s",
                                 optarg);
            break;
        case 'F': {
            char *end;
            double v = strtod(optarg, &end);
            if (end == optarg || *end || !(v > 1.0) || !isfinite(v))
                return cli_usage(CMD, "--search-factor '%s': expected a number > 1", optarg);
            cfg.search_factor = v;
            break;
        }
        case 'P':
            if (parse_pos_int(optarg, 4, 10000, &cfg.ga.population) != 0)
                return cli_usage(CMD, "--population '%s': expected an integer 4..10000", optarg);
            break;
        case 'G':
            if (parse_pos_int(optarg, 1, 1000000, &cfg.ga.generations) != 0)
                return cli_usage(CMD, "--generations '%s': expected an integer 1..1000000",
                                 optarg);
            break;
        case 'o': output = optarg; break;
        case 'q': quiet = 1; break;
        case 'h': usage(stdout); return 0;
        default: return cli_usage(CMD, "unknown option");
        }
    }
    if (optind < argc)
        return cli_usage(CMD, "unexpected argument '%s'", argv[optind]);
    if (!measured)
        return cli_usage(CMD, "--measured FILE is required");
    if (!output)
        return cli_usage(CMD, "-o P.json is required");
    if (history && strcmp(history, "-") == 0 && strcmp(output, "-") == 0)
        return cli_usage(CMD, "--history and -o cannot both be stdout");
    if (history && cfg.method == EMA_TIRE_FIT_METHOD_LM)
        return cli_usage(CMD, "--history needs the genetic algorithm (--method ga or ga+lm)");

    ema_error err;
    ema_error_clear(&err);
    ema_tire_params start;
    if (start_path) {
        if (ema_tire_params_read(start_path, &start, &err) != EMA_OK)
            return cli_fail(CMD, &err);
    } else {
        ema_tire_params_default(&start);
    }
    ema_tire_measured *meas;
    if (ema_tire_measured_read(measured, &meas, &err) != EMA_OK)
        return cli_fail(CMD, &err);
    ema_tire_fit_result *res = NULL;
    ema_status st = ema_tire_fit_identify(meas, &start, &cfg, &res, &err);
    if (st != EMA_OK) {
        if (st == EMA_ESINGULAR)
            cli_error(CMD, "%s: %s; fix some parameters (--free) or fit more modes (--use)",
                      measured, ema_error_detail(&err));
        else
            cli_error(CMD, "%s: %s", measured, ema_error_detail(&err));
        ema_tire_fit_result_free(res);
        ema_tire_measured_free(meas);
        return EXIT_RUNTIME;
    }
    int rc = 0;
    if (history) {
        cli_register_output(history);
        if (ema_tire_fit_history_write(history, res, &err) != EMA_OK)
            rc = cli_fail(CMD, &err);
    }
    if (rc == 0) {
        cli_register_output(output);
        if (ema_tire_params_write(output, &res->params, &err) != EMA_OK)
            rc = cli_fail(CMD, &err);
    }
    if (rc == 0 && !quiet)
        print_table(strcmp(output, "-") == 0 ? stderr : stdout, meas, &cfg, res);
    ema_tire_fit_result_free(res);
    ema_tire_measured_free(meas);
    return rc;
}
