/* `ema diagnose`: what the paper's tire model gets wrong on measured modes, which candidate
 * extension explains it, and how much better the extended model does. */
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "ema/campaign.h"
#include "ema/diagnose.h"
#include "ema/identify.h"
#include "ema/uff.h"

static const char *cmd = "diagnose";

static void usage(FILE *out)
{
    fprintf(out,
            "Usage: ema diagnose --measured FILE [--frf FRF.uff] [--campaign C.json]\n"
            "                    [--effects a,b,...] [--params P.json] [--n-segments N]\n"
            "                    [--uncertainty-pct U] [--seed S] -o DIAG.json [--md DIAG.md]\n"
            "                    [--damped-params P.json] [-q]\n"
            "Identify the paper's tire model and every candidate extension on measured modes\n"
            "(genetic algorithm + bounded Levenberg-Marquardt; m_t is the scale, m_s is identified\n"
            "when there are enough modes), each mode weighed by its frequency uncertainty; score\n"
            "them (RMS and largest error, AICc, BIC, leave-one-mode-out error) and name the cause\n"
            "when one beats the baseline decisively (AICc lower by 10, cross-validated error 1.5\n"
            "times lower) and moves a predicted frequency by more than its uncertainty.\n"
            "Also the paper's procedure: both identified from the modes of n = 3..6, all predicted.\n"
            "Measured damping ratios are fitted by proportional laws and by a modal strain-energy\n"
            "law (one loss factor per stiffness term of the model named), ranked by AICc.\n\n"
            "  --measured FILE   CSV table (family, sections, frequency_hz[, damping_pct,\n"
            "                    frequency_uncertainty_hz]) or ema-modes-1 file (family and n\n"
            "                    classified from the shapes; a (family, n) found twice is a\n"
            "                    split doublet; optional per-mode frequency_uncertainty_hz)\n"
            "  --frf FRF.uff     FRFs (UFF 58): rim/tread response level, resonance levels and\n"
            "                    anti-resonances as further evidence; with modes identified per\n"
            "                    wavenumber, also identified on the whole set when an extension\n"
            "                    that breaks the axisymmetry ranks first without being named\n"
            "                    (or the baseline leaves a model error): the whole-set check\n"
            "  --campaign C.json campaign whose points name the parts (tread, sidewall, rim) of\n"
            "                    the FRF nodes\n"
            "  --effects LIST    candidates (default all): sidewall-distributed-mass,\n"
            "                    sidewall-shear-coupling, rim-flexibility, tread-rotary-inertia,\n"
            "                    tangential-stiffness, nonuniformity, sensor-mass\n"
            "  --params P.json   start values and fixed parameters (default GL073A)\n"
            "  --n-segments N    fit the FD model of N segments instead of the continuous one\n"
            "  --uncertainty-pct U  frequency uncertainty of a mode that states none, %% of\n"
            "                    its frequency (default 0.1)\n"
            "  --seed S          genetic algorithm seed (default 1)\n"
            "  -o, --output F    ema-diagnosis-1 JSON ('-' = stdout)\n"
            "  --md F            Markdown report with the per-mode table\n"
            "  --damped-params P.json\n"
            "                    the model named with the best damping law as an ema-tire-1\n"
            "                    file (rayleigh as itself, the other laws as modal ratios per\n"
            "                    family and n) for ema tire predict|frf\n"
            "  -q, --quiet       no summary on stdout\n"
            "  -h, --help        this text\n");
}

/* give the FRF set's points the parts of the campaign's points (the campaign's points table
 * when the FRF file has none, as UFF 58 files do not) */
static void parts_from_campaign(ema_frf_set *set, const ema_campaign *camp)
{
    if (set->n_points == 0 &&
        ema_frf_set_set_points(set, camp->points, camp->n_points, NULL) == EMA_OK)
        return;
    for (size_t i = 0; i < set->n_points; i++) {
        const ema_point *q = ema_campaign_point(camp, set->points[i].node);
        if (q && q->part[0])
            snprintf(set->points[i].part, sizeof set->points[i].part, "%s", q->part);
    }
}

/* The whole-set check (ema/diagnose.h): identify set on the whole set over band_hz, as
 * `ema modes --no-wavenumber` does, diagnose those modes with the same settings and settle. */
static void whole_set_check(const char *cmd, const ema_frf_set *set, const double *band_hz,
                            const ema_diagnose_config *cfg, ema_diagnose_result **res, int quiet)
{
    ema_error err;
    ema_error_clear(&err);
    ema_identify_config ic = ema_identify_config_default();
    ic.route = EMA_ROUTE_WHOLE_SET;
    ic.modal.band_hz[0] = band_hz[0], ic.modal.band_hz[1] = band_hz[1];
    ema_identify_result ir;
    memset(&ir, 0, sizeof ir);
    ema_tire_measured *m2 = NULL;
    ema_diagnose_frf_evidence ev2;
    ema_diagnose_result *ws = NULL;
    int progress = cli_progress_enabled(quiet);
    if (progress)
        cli_progress(cmd, "identifying on the whole set");
    ema_status st = ema_identify(set, &ic, &ir, &err);
    if (progress)
        cli_progress_done();
    if (!st)
        st = ema_diagnose_measured_from_modes(ir.modes, &cfg->start, &m2, NULL, &err);
    if (!st) {
        /* the identification's own uncertainty, as from a modes file */
        ema_tire_measured_uncertainty_from_modes(m2, ir.modes);
        st = ema_diagnose_frf_evidence_compute(set, m2, &ev2, &err);
    }
    if (!st)
        st = ema_diagnose_run(m2, &ev2, cfg, &ws, &err);
    if (st) {
        char why[256];
        snprintf(why, sizeof why, "the whole set: %s", ema_error_detail(&err));
        ema_diagnose_check_failed(*res, why);
    } else {
        ema_diagnose_check_settle(res, ws);
    }
    ema_tire_measured_free(m2);
    ema_identify_result_free(&ir);
}

/* 1 if path (not stdin) starts with '{' after white space: an ema-modes-1 file */
static int is_modes_file(const char *path)
{
    if (strcmp(path, "-") == 0)
        return 0;
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return 0;
    int c;
    do
        c = getc(fp);
    while (c == ' ' || c == '\t' || c == '\n' || c == '\r');
    fclose(fp);
    return c == '{';
}

int cmd_diagnose(int argc, char **argv)
{
    enum { O_MEAS = 256, O_FRF, O_CAMP, O_EFF, O_PAR, O_NSEG, O_SEED, O_MD, O_UNC, O_DPAR };
    static const struct option opts[] = {
        {"measured", required_argument, 0, O_MEAS}, {"frf", required_argument, 0, O_FRF},
        {"campaign", required_argument, 0, O_CAMP}, {"effects", required_argument, 0, O_EFF},
        {"params", required_argument, 0, O_PAR},    {"n-segments", required_argument, 0, O_NSEG},
        {"seed", required_argument, 0, O_SEED},     {"md", required_argument, 0, O_MD},
        {"damped-params", required_argument, 0, O_DPAR},
        {"output", required_argument, 0, 'o'},      {"quiet", no_argument, 0, 'q'},
        {"uncertainty-pct", required_argument, 0, O_UNC},
        {"help", no_argument, 0, 'h'},              {0, 0, 0, 0}};
    const char *meas_path = NULL, *frf_path = NULL, *camp_path = NULL, *effects = NULL;
    const char *par_path = NULL, *out = NULL, *md = NULL, *dpar = NULL;
    int quiet = 0;
    ema_diagnose_config cfg;
    ema_diagnose_config_default(&cfg);
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:qh", opts, NULL)) != -1) {
        char *end;
        switch (c) {
        case O_MEAS: meas_path = optarg; break;
        case O_FRF: frf_path = optarg; break;
        case O_CAMP: camp_path = optarg; break;
        case O_EFF: effects = optarg; break;
        case O_PAR: par_path = optarg; break;
        case O_NSEG: {
            long v = strtol(optarg, &end, 10);
            if (end == optarg || *end || (v != 0 && (v < 3 || v > EMA_TIRE_MAX_SEGMENTS_DFT)))
                return cli_usage(cmd, "--n-segments '%s': expected 0 or 3..%d", optarg,
                                 EMA_TIRE_MAX_SEGMENTS_DFT);
            cfg.n_segments = (int)v;
            break;
        }
        case O_SEED: {
            unsigned long long v = strtoull(optarg, &end, 10);
            if (end == optarg || *end)
                return cli_usage(cmd, "--seed '%s': expected an integer >= 0", optarg);
            cfg.seed = v;
            break;
        }
        case O_MD: md = optarg; break;
        case O_UNC: {
            double v = strtod(optarg, &end);
            if (end == optarg || *end || !(v > 0 && v <= 10))
                return cli_usage(cmd, "--uncertainty-pct '%s': expected a number in (0, 10]",
                                 optarg);
            cfg.uncertainty_default = v / 100.0;
            if (cfg.uncertainty_min > cfg.uncertainty_default)
                cfg.uncertainty_min = cfg.uncertainty_default;
            break;
        }
        case O_DPAR: dpar = optarg; break;
        case 'o': out = optarg; break;
        case 'q': quiet = 1; break;
        case 'h': usage(stdout); return 0;
        default: return cli_usage(cmd, "unknown option");
        }
    }
    if (optind < argc)
        return cli_usage(cmd, "unexpected argument '%s'", argv[optind]);
    if (!meas_path)
        return cli_usage(cmd, "--measured FILE is required");
    if (!out)
        return cli_usage(cmd, "-o DIAG.json is required");
    if (effects) {
        cfg.effects = 0;
        char buf[1024];
        snprintf(buf, sizeof buf, "%s", effects);
        for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
            ema_tire_effect e;
            if (ema_tire_effect_parse(tok, &e))
                return cli_usage(cmd, "--effects: '%s' is not a candidate (sidewall-distributed-"
                                 "mass, sidewall-shear-coupling, rim-flexibility, tread-rotary-"
                                 "inertia, tangential-stiffness, nonuniformity, sensor-mass)",
                                 tok);
            if (e != EMA_TIRE_EFFECT_NONE)
                cfg.effects |= 1u << e;
        }
    }
    ema_error err;
    ema_error_clear(&err);
    if (par_path) {
        if (ema_tire_params_read(par_path, &cfg.start, &err))
            return cli_fail(cmd, &err);
        cfg.start.effect = EMA_TIRE_EFFECT_NONE;
    }
    ema_tire_measured *meas = NULL;
    int per_wavenumber = 0; /* the measured modes were identified per wavenumber */
    double band_hz[2] = {0, 0};
    if (is_modes_file(meas_path)) {
        /* identified modes: classified from the shapes, rim modes left out */
        ema_mode_set *ms = NULL;
        if (ema_modes_read(meas_path, &ms, &err))
            return cli_fail(cmd, &err);
        ema_status ms_st = ema_diagnose_measured_from_modes(ms, &cfg.start, &meas, NULL, &err);
        per_wavenumber = strcmp(ms->route, "wavenumber") == 0;
        band_hz[0] = ms->band_hz[0], band_hz[1] = ms->band_hz[1];
        ema_mode_set_free(ms);
        if (ms_st == EMA_OK && (ms_st = ema_tire_measured_read_uncertainty(meas, meas_path, &err))) {
            ema_tire_measured_free(meas);
            return cli_fail(cmd, &err);
        }
        if (ms_st) {
            cli_error(cmd, "%s: %s", meas_path, ema_error_detail(&err));
            return EXIT_RUNTIME;
        }
    } else if (ema_tire_measured_read(meas_path, &meas, &err)) {
        return cli_fail(cmd, &err);
    }
    int rc = EXIT_RUNTIME;
    ema_diagnose_frf_evidence ev;
    int have_ev = 0;
    ema_diagnose_result *res = NULL;
    ema_frf_set *set = NULL;
    if (frf_path) {
        if (cli_read_frf_set(cmd, frf_path, &set, &err))
            goto fail;
        if (camp_path) {
            ema_campaign *camp = NULL;
            if (ema_campaign_read(camp_path, &camp, &err))
                goto fail;
            parts_from_campaign(set, camp);
            ema_campaign_free(camp);
        }
        ema_status st = ema_diagnose_frf_evidence_compute(set, meas, &ev, &err);
        if (st) {
            cli_error(cmd, "%s: %s", frf_path, ema_error_detail(&err));
            goto done;
        }
        have_ev = 1;
    }
    if (ema_diagnose_run(meas, have_ev ? &ev : NULL, &cfg, &res, &err)) {
        cli_error(cmd, "%s: %s", meas_path, ema_error_detail(&err));
        goto done;
    }
    if (per_wavenumber && ema_diagnose_check_wanted(res)) {
        if (!set)
            ema_diagnose_check_failed(res, "no FRFs (--frf) to identify on the whole set");
        else
            whole_set_check(cmd, set, band_hz, &cfg, &res, quiet);
    }
    if (dpar && !res->damping) {
        cli_error(cmd, "%s: --damped-params: %s", meas_path, res->damping_note);
        goto done;
    }
    cli_register_output(out);
    if (ema_diagnose_write_json(out, res, &err))
        goto fail;
    if (md) {
        cli_register_output(md);
        if (ema_diagnose_write_md(md, res, &err))
            goto fail;
    }
    if (dpar) {
        ema_tire_params dp = res->cand[res->best].params;
        cli_register_output(dpar);
        if (ema_tire_damping_apply(res->damping, res->damping->best, &dp, &err) ||
            ema_tire_params_write(dpar, &dp, &err))
            goto fail;
    }
    if (!quiet && strcmp(out, "-") != 0 && !(md && strcmp(md, "-") == 0) &&
        !(dpar && strcmp(dpar, "-") == 0)) {
        printf("%-27s %3s %8s %8s %9s %9s %9s %s\n", "candidate", "k", "rms_%", "max_%", "AICc",
               "dAICc", "cv_rms_%", "effect parameter");
        for (size_t k = 0; k < res->n_candidates; k++) {
            const ema_diagnose_candidate *cd = &res->cand[k];
            if (!cd->ok) {
                printf("%-27s fit failed\n", ema_tire_effect_name(cd->effect));
                continue;
            }
            const ema_tire_effect_param_info *pi = ema_tire_effect_param(cd->effect);
            printf("%-27s %3d %8.3f %8.3f %9.1f %+9.1f %9.3f", ema_tire_effect_name(cd->effect),
                   cd->n_params, cd->rms_error_pct, cd->max_error_pct, cd->aicc,
                   cd->aicc - res->cand[0].aicc, cd->cv_rms_error_pct);
            if (pi)
                printf(" %s = %.4g", pi->symbol, cd->effect_value);
            printf("\n");
        }
        printf("best: %s\n", ema_tire_effect_name(res->cand[res->best].effect));
        const ema_diagnose_candidate *cb = &res->cand[res->best];
        printf("free parameters of %s:", ema_tire_effect_name(cb->effect));
        for (int j = 0; j < cb->n_free; j++) {
            const char *nm = cb->free_id[j] == EMA_DIAGNOSE_PARAM_EFFECT
                                 ? ema_tire_effect_param(cb->effect)->symbol
                                 : ema_tire_fit_param_name(cb->free_id[j]);
            if (cb->at_bound[j])
                printf(" %s = %.4g (at a bound)", nm, cb->value[j]);
            else
                printf(" %s = %.4g +- %.2g", nm, cb->value[j], cb->std_error[j]);
        }
        printf("\n%s\n", res->evidence);
        const ema_tire_damping_result *dr = res->damping;
        if (dr) {
            printf("\n%-27s %3s %8s %8s %9s %9s %s\n", "damping law", "k", "rms_pts", "max_pts",
                   "AICc", "cv_rms_pts", "parameters");
            for (size_t k = 0; k < dr->n_candidates; k++) {
                const ema_tire_damping_candidate *dc = &dr->cand[k];
                if (!dc->ok) {
                    printf("%-27s not fitted\n", ema_tire_damping_law_name(dc->law));
                    continue;
                }
                printf("%-27s %3d %8.3f %8.3f %9.1f %9.3f", ema_tire_damping_law_name(dc->law),
                       dc->n_params, dc->rms_error_pts, dc->max_error_pts, dc->aicc,
                       dc->cv_rms_error_pts);
                for (int j = 0; j < dc->n_params; j++)
                    printf(dc->at_bound[j] ? " %s = 0 (bound)" : " %s = %.4g +- %.2g",
                           dc->param_name[j], dc->value[j], dc->std_error[j]);
                printf("\n");
            }
            printf("damping best: %s\n%s\n",
                   ema_tire_damping_law_name(dr->cand[dr->best].law), dr->evidence);
        } else {
            printf("damping: %s\n", res->damping_note);
        }
    }
    rc = 0;
    goto done;
fail:
    cli_fail(cmd, &err);
done:
    ema_frf_set_free(set);
    ema_diagnose_result_free(res);
    ema_tire_measured_free(meas);
    return rc;
}
