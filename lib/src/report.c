/* The campaign report's stage runner: the chain run stage by stage into files (the page is built
 * from them by report_page.c). See docs/report.md. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "ema/report.h"
#include "ema/campaign.h"
#include "ema/frf.h"
#include "ema/io.h"
#include "ema/mac.h"
#include "ema/modal.h"
#include "ema/modes.h"
#include "ema/plot.h"
#include "ema/tire.h"
#include "ema/tire_fit.h"
#include "ema/identify.h"
#include "ema/uff.h"
#include "internal.h"
#include "json_util.h"
#include "report_private.h"


void ema_report_config_default(ema_report_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
}

void ema_report_log_add(ema_report_log *log, const char *name, int done, const char *note,
                        const char *files, double seconds)
{
    if (!log || log->n_stages >= EMA_REPORT_MAX_STAGES)
        return;
    ema_report_stage *s = &log->stages[log->n_stages++];
    memset(s, 0, sizeof *s);
    ema_strlcpy(s->name, name, sizeof s->name);
    s->done = done;
    ema_strlcpy(s->note, note ? note : "", sizeof s->note);
    ema_strlcpy(s->files, files ? files : "", sizeof s->files);
    s->seconds = seconds;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---------------------------------------------------------------------------------------------
 * Stage files written by the run.
 * ------------------------------------------------------------------------------------------- */

static json_t *num_or_null(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

/* frf-report.json: the hit table of the FRF run. */
static ema_status write_frf_report(const char *path, const ema_campaign *c,
                                   const ema_frf_report *r, ema_error *err)
{
    json_t *root = json_object(), *recs = json_array();
    if (!root || !recs) {
        json_decref(root), json_decref(recs);
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    }
    json_object_set_new(root, "format", json_string("ema-frf-report-1"));
    json_object_set_new(root, "fs_hz", json_real(r->fs_hz));
    json_object_set_new(root, "block_s", json_real(r->block_s));
    json_object_set_new(root, "df_hz", json_real(r->df_hz));
    json_object_set_new(root, "force_window_s", json_real(r->force_window_s));
    json_object_set_new(root, "exp_window_tau_s", json_real(r->exp_tau_s));
    json_object_set_new(root, "estimator", json_string(ema_estimator_name(c->processing.estimator)));
    for (size_t i = 0; i < r->n_recordings; i++) {
        const ema_frf_recording_report *q = &r->recordings[i];
        json_t *o = json_object(), *hits = json_array(), *coh = json_array();
        json_object_set_new(o, "file", json_string(c->recordings[i].file_given));
        json_object_set_new(o, "excitation_node", json_integer(c->recordings[i].excitation_node));
        json_object_set_new(o, "n_found", json_integer((json_int_t)q->n_found));
        json_object_set_new(o, "n_accepted", json_integer((json_int_t)q->n_accepted));
        json_object_set_new(o, "min_coherence", num_or_null(q->min_coherence));
        size_t nr = c->n_channels - 1 < 16 ? c->n_channels - 1 : 16;
        for (size_t j = 0; j < nr; j++)
            json_array_append_new(coh, num_or_null(q->min_coherence_resp[j]));
        json_object_set_new(o, "min_coherence_resp", coh);
        for (size_t h = 0; h < q->n_hits; h++) {
            const ema_hit *hit = &q->hits[h];
            json_t *ho = json_object();
            json_object_set_new(ho, "trigger_s", json_real((double)hit->trigger / r->fs_hz));
            json_object_set_new(ho, "peak_n", json_real(hit->peak_n));
            json_object_set_new(ho, "verdict", json_string(ema_hit_verdict_name(hit->verdict)));
            json_object_set_new(ho, "reason", json_string(hit->reason));
            json_array_append_new(hits, ho);
        }
        json_object_set_new(o, "hits", hits);
        json_array_append_new(recs, o);
    }
    json_object_set_new(root, "recordings", recs);
    ema_status st = ema_json_write(path, root, err);
    json_decref(root);
    return st;
}

/* The modes stage's identification (as ema modes): the highest order is lowered by a quarter
 * at a time while the band has too few lines for it. */
static ema_status run_identify(const ema_frf_set *set, const ema_report_config *cfg,
                               ema_identify_result *res, char *note, size_t cap, ema_error *err)
{
    note[0] = '\0';
    ema_identify_config ic = ema_identify_config_default();
    ic.modal.band_hz[0] = cfg->band_hz[0];
    ic.modal.band_hz[1] = cfg->band_hz[1];
    if (cfg->order_max > 0)
        ic.modal.order_max = cfg->order_max, ic.order_max_given = 1;
    ic.method = !cfg->method ? 0 : strcmp(cfg->method, "plscf") == 0 ? 2 : 1;
    ic.route = cfg->whole_set ? EMA_ROUTE_WHOLE_SET
               : cfg->wavenumber ? EMA_ROUTE_WAVENUMBER : EMA_ROUTE_AUTO;
    ema_status st;
    int lowered = 0;
    for (;;) {
        st = ema_identify(set, &ic, res, err);
        if (st != EMA_EINVAL || ic.modal.order_max <= ic.modal.order_min + 2 ||
            !(strstr(ema_error_detail(err), "equations") || strstr(ema_error_detail(err), "lines")))
            break;
        if (!ic.order_max_given && ic.method == 2)
            ic.modal.order_max = ema_plscf_default_order_max(set, &ic.modal);
        ic.modal.order_max = ic.modal.order_max * 3 / 4;
        ic.order_max_given = 1;
        lowered = 1;
    }
    if (st)
        return st;
    const ema_mode_set *ms = res->modes;
    size_t l = 0;
    if (!strcmp(ms->route, "wavenumber"))
        l += (size_t)snprintf(note + l, cap - l, "Identified per circumferential wavenumber over "
                              "a ring of %d points. ", ms->ring_points);
    else
        l += (size_t)snprintf(note + l, cap - l, "Identified on the whole set%s%s. ",
                              res->note[0] ? " (" : "", res->note[0] ? res->note : "");
    if (ms->n_excluded_frfs && l < cap)
        l += (size_t)snprintf(note + l, cap - l, "%zu FRFs left out (zero, constant or at the "
                              "noise floor)%s. ", ms->n_excluded_frfs,
                              ms->n_excluded_dofs ? "; their DOFs have zero shape entries" : "");
    if (lowered && l < cap)
        snprintf(note + l, cap - l, "Highest model order lowered to %d (too few lines in the "
                 "band). ", ic.modal.order_max);
    return EMA_OK;
}

/* One row per FRF: its synthesis error over the band, and why it was left out of the
 * identification (empty if used). An FRF with nothing measured (zero) has no relative error:
 * empty fields. */
static ema_status write_synth_errors(const char *path, const ema_frf_set *meas,
                                     const ema_frf_set *syn, const double *band,
                                     const ema_identify_result *idr, ema_error *err)
{
    ema_outfile of;
    ema_status st = ema_outfile_open(&of, path, err);
    if (st)
        return st;
    fprintf(of.fp, "frf,response,reference,error_pct,error_db,frac,excluded\n");
    for (size_t i = 0; i < meas->n_frf; i++) {
        double l2, frac;
        ema_error e2;
        const char *why = "";
        if (idr->excluded && idr->excluded[i])
            why = idr->screen && idr->screen[i].verdict != EMA_FRF_LIVE
                      ? ema_frf_verdict_name(idr->screen[i].verdict)
                      : "row";
        st = ema_synth_error(meas, syn, i, band, &l2, &frac, &e2);
        if (st && !(why[0] && st == EMA_EINVAL)) {
            *err = e2;
            ema_outfile_abort(&of);
            return st;
        }
        if (st)
            fprintf(of.fp, "%zu,%d,%d,,,,%s\n", i + 1, meas->resp_node[i], meas->ref_node[i], why);
        else
            fprintf(of.fp, "%zu,%d,%d,%.4f,%.4f,%.6f,%s\n", i + 1, meas->resp_node[i],
                    meas->ref_node[i], 100 * l2, 20 * log10(l2 > 0 ? l2 : 1e-300), frac, why);
    }
    return ema_outfile_commit(&of, err);
}

static ema_status write_tire_fit(const char *dir, const ema_tire_measured *meas,
                                 const ema_tire_fit_result *r, ema_error *err)
{
    char path[PATH_CAP];
    ema_outfile of;
    ema_rp_join(path, sizeof path, dir, "tire-fit.csv");
    ema_status st = ema_outfile_open(&of, path, err);
    if (st)
        return st;
    /* a standard error the fit could not give (ill-conditioned Jacobian) is an empty field,
     * never NaN */
    fprintf(of.fp, "order,family,n,measured_hz,predicted_hz,predicted_std_hz,error_pct,fitted\n");
    for (size_t i = 0; i < meas->n_modes; i++) {
        const ema_tire_measured_mode *m = &meas->modes[i];
        char sd[32] = "";
        if (isfinite(r->predicted_std_hz[i]))
            snprintf(sd, sizeof sd, "%.6g", r->predicted_std_hz[i]);
        fprintf(of.fp, "%d,%s,%d,%.6f,%.6f,%s,%.4f,%d\n", m->order,
                ema_tire_family_name(m->family), m->n, m->frequency_hz, r->predicted_hz[i], sd,
                r->error_pct[i], r->used[i]);
    }
    if ((st = ema_outfile_commit(&of, err)))
        return st;
    ema_rp_join(path, sizeof path, dir, "tire-fit-params.csv");
    if ((st = ema_outfile_open(&of, path, err)))
        return st;
    fprintf(of.fp, "parameter,unit,value,std_error,rel_std_error_pct\n");
    for (int j = 0; j < r->n_free; j++) {
        char sd[32] = "", rel[32] = "";
        if (isfinite(r->std_error[j]) && isfinite(r->rel_std_error[j])) {
            snprintf(sd, sizeof sd, "%.6g", r->std_error[j]);
            snprintf(rel, sizeof rel, "%.4f", 100 * r->rel_std_error[j]);
        }
        fprintf(of.fp, "%s,%s,%.8g,%s,%s\n", ema_tire_fit_param_name(r->free_id[j]),
                ema_tire_fit_param_unit(r->free_id[j]), r->value[j], sd, rel);
    }
    fprintf(of.fp, "objective,-,%.6g,,\n", r->objective);
    fprintf(of.fp, "modes_fitted,-,%zu,,\n", r->n_used);
    if ((st = ema_outfile_commit(&of, err)))
        return st;
    /* The model's two branches over n, for the frequency-against-n plot. */
    int n_hi = 2;
    for (size_t i = 0; i < meas->n_modes; i++)
        if (meas->modes[i].n + 2 > n_hi)
            n_hi = meas->modes[i].n + 2;
    if (n_hi > EMA_TIRE_MAX_N)
        n_hi = EMA_TIRE_MAX_N;
    ema_rp_join(path, sizeof path, dir, "tire-model.csv");
    if ((st = ema_outfile_open(&of, path, err)))
        return st;
    fprintf(of.fp, "n,f_same_hz,f_opposite_hz\n");
    for (int n = 0; n <= n_hi; n++) {
        double f[2];
        if ((st = ema_tire_continuous(&r->params, n, f, NULL, err))) {
            ema_outfile_abort(&of);
            return st;
        }
        fprintf(of.fp, "%d,%.6f,%.6f\n", n, f[0], f[1]);
    }
    if ((st = ema_outfile_commit(&of, err)))
        return st;
    ema_rp_join(path, sizeof path, dir, "tire-params.json");
    return ema_tire_params_write(path, &r->params, err);
}

/* Keep the modes of m inside [lo, hi] Hz (a new set). */
static ema_status modes_in_band(const ema_mode_set *m, double lo, double hi, ema_mode_set **out,
                                ema_error *err)
{
    size_t n = 0;
    for (size_t k = 0; k < m->n_modes; k++)
        n += m->modes[k].frequency_hz >= lo && m->modes[k].frequency_hz <= hi;
    ema_mode_set *s = NULL;
    ema_status st = ema_mode_set_alloc(&s, n, m->n_dof, err);
    if (st)
        return st;
    memcpy(s->method, m->method, sizeof s->method);
    memcpy(s->frf_type, m->frf_type, sizeof s->frf_type);
    memcpy(s->scaling, m->scaling, sizeof s->scaling);
    s->band_hz[0] = lo;
    s->band_hz[1] = hi;
    memcpy(s->dof_node, m->dof_node, m->n_dof * sizeof *s->dof_node);
    memcpy(s->dof_dir, m->dof_dir, m->n_dof * sizeof *s->dof_dir);
    for (size_t k = 0, j = 0; k < m->n_modes; k++) {
        if (!(m->modes[k].frequency_hz >= lo && m->modes[k].frequency_hz <= hi))
            continue;
        double complex *sh = s->modes[j].shape;
        s->modes[j] = m->modes[k];
        s->modes[j].shape = sh;
        s->modes[j].index = (int)j + 1;
        memcpy(sh, m->modes[k].shape, m->n_dof * sizeof *sh);
        j++;
    }
    if (m->n_points && (st = ema_mode_set_set_points(s, m->points, m->n_points, err))) {
        ema_mode_set_free(s);
        return st;
    }
    *out = s;
    return EMA_OK;
}

static void progress(const ema_report_config *cfg, const char *stage, double f)
{
    if (cfg->progress)
        cfg->progress(cfg->progress_ctx, stage, f);
}

typedef struct frf_progress_ctx {
    const ema_report_config *cfg;
} frf_progress_ctx;

static void frf_progress(void *ctx, size_t done, size_t total)
{
    const frf_progress_ctx *p = ctx;
    progress(p->cfg, "frf", 0.4 * (double)done / (double)(total ? total : 1));
}

ema_status ema_report_run(const ema_report_config *cfg, ema_report_log *log, ema_error *err)
{
    if (log)
        memset(log, 0, sizeof *log);
    if (!cfg || !cfg->campaign_path || !cfg->out_dir)
        return ema_fail(err, EMA_EINVAL, "report: campaign and output folder are required");
    if (cfg->order_max != 0 && (cfg->order_max < 2 || cfg->order_max > 2000))
        return ema_fail(err, EMA_EINVAL, "report: order_max = %d: expected 0 or 2..2000",
                        cfg->order_max);
    if (cfg->method && strcmp(cfg->method, "lsce") && strcmp(cfg->method, "plscf"))
        return ema_fail(err, EMA_EINVAL, "report: method \"%s\": expected lsce or plscf",
                        cfg->method);
    const char *dir = cfg->out_dir;
    char path[PATH_CAP], note[512];
    ema_campaign *camp = NULL;
    ema_frf_set *set = NULL, *syn = NULL;
    ema_frf_report *rep = NULL;
    ema_stab_diagram *d = NULL;
    ema_identify_result idr;
    memset(&idr, 0, sizeof idr);
    double *lower = NULL;
    ema_mode_set *ms = NULL, *model = NULL, *model_band = NULL;
    ema_mac_result *mac = NULL, *xmac = NULL;
    ema_tire_measured *meas = NULL;
    ema_tire_fit_result *tf = NULL;
    ema_error e2;
    ema_status st;

    /* ---- FRFs ---- */
    double t0 = now_s();
    progress(cfg, "frf", 0.0);
    if ((st = ema_campaign_read(cfg->campaign_path, &camp, err)))
        goto done;
    ema_frf_run_options ro;
    ema_frf_run_options_default(&ro);
    ro.n_threads = cfg->n_threads;
    frf_progress_ctx pc = {cfg};
    ro.progress = frf_progress;
    ro.progress_ctx = &pc;
    if ((st = ema_frf_run(camp, &ro, &set, &rep, err)))
        goto done;
    ema_rp_join(path, sizeof path, dir, "FRF.uff");
    if ((st = ema_uff_write_frf_set(path, set, 0, err)))
        goto done;
    ema_rp_join(path, sizeof path, dir, "frf-report.json");
    if ((st = write_frf_report(path, camp, rep, err)))
        goto done;
    snprintf(note, sizeof note, "%zu FRFs, %zu lines from %g Hz by %g Hz", set->n_frf,
             set->n_freq, set->f0_hz, set->df_hz);
    ema_report_log_add(log, "frf", 1, note, "FRF.uff frf-report.json", now_s() - t0);

    /* ---- modes ---- */
    t0 = now_s();
    progress(cfg, "modes", 0.4);
    if ((st = run_identify(set, cfg, &idr, note, sizeof note, err)))
        goto modal_fail;
    ms = idr.modes;
    d = idr.diagram;
    idr.modes = NULL;
    idr.diagram = NULL;
    /* the residuals of the FRFs used, zero for those left out */
    if (!(lower = ema_calloc(2 * set->n_frf, sizeof *lower))) {
        st = ema_fail(err, EMA_ENOMEM, "report: out of memory");
        goto done;
    }
    for (size_t i = 0, j = 0; i < set->n_frf; i++)
        if (!idr.excluded[i]) {
            lower[i] = idr.fit->lower[j];
            lower[set->n_frf + i] = idr.fit->upper[j];
            j++;
        }
    /* Family and wavenumber of each mode from its shape (tread DFT, sidewall phase; folded
     * wavenumbers above N/2 told apart by frequency). */
    int n_classified = (int)ema_tire_modes_classify(ms);
    ema_rp_join(path, sizeof path, dir, "stabilization.csv");
    if ((st = ema_stab_write_csv(d, path, err)))
        goto done;
    ema_rp_join(path, sizeof path, dir, "modes.json");
    if ((st = ema_modes_write(path, ms, err)))
        goto done;
    {
        size_t l = strlen(note);
        snprintf(note + l, sizeof note - l, "%zu modes (orders %d..%d, %zu poles); %d classified "
                 "into family and n", ms->n_modes, d->order_min, d->order_max, d->n_poles,
                 n_classified);
    }
    ema_report_log_add(log, "modes", 1, note, "modes.json stabilization.csv", now_s() - t0);

    /* ---- synthesis ---- */
    t0 = now_s();
    progress(cfg, "synth", 0.6);
    double band[2] = {ms->band_hz[0], ms->band_hz[1]};
    if ((st = ema_synth_frf(ms, NULL, set, lower, lower + set->n_frf, &syn, &e2)) == EMA_OK) {
        ema_rp_join(path, sizeof path, dir, "synth.uff");
        if ((st = ema_uff_write_frf_set(path, syn, 0, err)))
            goto done;
        ema_rp_join(path, sizeof path, dir, "synth-errors.csv");
        if ((st = write_synth_errors(path, set, syn, band, &idr, err)))
            goto done;
        ema_report_log_add(log, "synth", 1, "all modes with the fitted residuals",
                           "synth.uff synth-errors.csv", now_s() - t0);
    } else {
        ema_report_log_add(log, "synth", 0, ema_error_detail(&e2), NULL, now_s() - t0);
    }

    /* ---- AutoMAC ---- */
    t0 = now_s();
    progress(cfg, "mac", 0.65);
    if (ema_mac_compute(ms, NULL, NULL, &mac, &e2) == EMA_OK) {
        ema_rp_join(path, sizeof path, dir, "mac.csv");
        if ((st = ema_mac_write_csv(path, ms, ms, mac, err)))
            goto done;
        snprintf(note, sizeof note, "AutoMAC over %zu DOFs", mac->n_dof);
        ema_report_log_add(log, "mac", 1, note, "mac.csv", now_s() - t0);
    } else {
        ema_report_log_add(log, "mac", 0, ema_error_detail(&e2), NULL, now_s() - t0);
    }

    /* ---- tire model fit ---- */
    t0 = now_s();
    progress(cfg, "tire-fit", 0.7);
    ema_tire_params start;
    if (cfg->params_path) {
        if ((st = ema_tire_params_read(cfg->params_path, &start, err)))
            goto done;
    } else {
        ema_tire_params_default(&start);
    }
    ema_tire_fit_config fc = ema_tire_fit_config_default();
    ema_status fst = ema_tire_measured_from_modes(ms, &meas, &e2);
    if (fst == EMA_OK)
        fst = ema_tire_fit_identify(meas, &start, &fc, &tf, &e2);
    if ((fst == EMA_OK || fst == EMA_ESINGULAR) && tf) {
        if ((st = write_tire_fit(dir, meas, tf, err)))
            goto done;
        snprintf(note, sizeof note, "%zu of %zu classified modes fitted (n = %d..%d, both "
                 "families), GA %d x %d then LM%s", tf->n_used, meas->n_modes, fc.use_n_min,
                 fc.use_n_max, fc.ga.population, fc.ga.generations,
                 fst == EMA_ESINGULAR ? "; Jacobian singular: no standard errors" : "");
        ema_report_log_add(log, "tire-fit", 1, note,
                           "tire-params.json tire-fit.csv tire-fit-params.csv tire-model.csv",
                           now_s() - t0);
    } else {
        ema_report_log_add(log, "tire-fit", 0, ema_error_detail(&e2), NULL, now_s() - t0);
    }

    /* ---- the fitted model's modes against the test ---- */
    t0 = now_s();
    progress(cfg, "model-mac", 0.85);
    if (tf) {
        ema_status mst = ema_tire_modes(&tf->params, 360, EMA_TIRE_SOLVER_DFT, 16, &model, &e2);
        double lo = ms->band_hz[0], hi = ms->band_hz[1];
        if (mst == EMA_OK)
            mst = modes_in_band(model, lo, hi, &model_band, &e2);
        if (mst == EMA_OK && model_band->n_modes == 0)
            mst = ema_fail(&e2, EMA_ENODATA, "no mode of the fitted model in %g..%g Hz", lo, hi);
        if (mst == EMA_OK)
            mst = ema_mac_compute(ms, model_band, NULL, &xmac, &e2);
        if (mst == EMA_OK) {
            ema_rp_join(path, sizeof path, dir, "model-modes.json");
            if ((st = ema_modes_write(path, model_band, err)))
                goto done;
            ema_rp_join(path, sizeof path, dir, "mac-model.csv");
            if ((st = ema_mac_write_csv(path, ms, model_band, xmac, err)))
                goto done;
            ema_rp_join(path, sizeof path, dir, "mac-model-pairs.csv");
            if ((st = ema_mac_write_pairs_csv(path, xmac, err)))
                goto done;
            snprintf(note, sizeof note, "fitted model, 360 segments, %zu modes in the band; "
                     "%zu DOFs matched by %s", model_band->n_modes, xmac->n_dof,
                     xmac->match == EMA_MAC_MATCH_GEOMETRY ? "part and angle" : "node");
            ema_report_log_add(log, "model-mac", 1, note,
                               "model-modes.json mac-model.csv mac-model-pairs.csv",
                               now_s() - t0);
        } else {
            ema_report_log_add(log, "model-mac", 0, ema_error_detail(&e2), NULL, now_s() - t0);
        }
    } else {
        ema_report_log_add(log, "model-mac", 0, "no fitted tire model", NULL, 0.0);
    }
    progress(cfg, "stages", 0.9);
    st = EMA_OK;
    goto done;
modal_fail:
    ema_error_prefix(err, "%s", cfg->campaign_path);
done:
    free(lower);
    ema_identify_result_free(&idr);
    ema_tire_fit_result_free(tf);
    ema_tire_measured_free(meas);
    ema_mac_result_free(mac);
    ema_mac_result_free(xmac);
    ema_mode_set_free(model);
    ema_mode_set_free(model_band);
    ema_mode_set_free(ms);
    ema_stab_diagram_free(d);
    ema_frf_set_free(syn);
    ema_frf_set_free(set);
    ema_frf_report_free(rep);
    ema_campaign_free(camp);
    return st;
}
