/* The campaign report: the chain run stage by stage into files, then an HTML page built from
 * those files. See docs/report.md. */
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
#include "ema/uff.h"
#include "internal.h"
#include "json_util.h"

#define PATH_CAP 4600

void ema_report_config_default(ema_report_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->method = "lsce";
    cfg->order_max = 40;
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

static void join(char *buf, size_t cap, const char *dir, const char *name)
{
    snprintf(buf, cap, "%s/%s", dir, name);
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

/* MAC matrix as CSV, the layout of `ema mac -o`. */
static ema_status write_mac_csv(const char *path, const ema_mode_set *a, const ema_mode_set *b,
                                const ema_mac_result *r, ema_error *err)
{
    ema_outfile of;
    ema_status st = ema_outfile_open(&of, path, err);
    if (st)
        return st;
    fprintf(of.fp, "f_a_hz\\f_b_hz");
    for (size_t j = 0; j < r->n_b; j++)
        fprintf(of.fp, ",%.6g", b->modes[j].frequency_hz);
    fputc('\n', of.fp);
    for (size_t i = 0; i < r->n_a; i++) {
        fprintf(of.fp, "%.6g", a->modes[i].frequency_hz);
        for (size_t j = 0; j < r->n_b; j++) {
            double v = r->mac[i + j * r->n_a];
            if (isfinite(v))
                fprintf(of.fp, ",%.6f", v);
            else
                fprintf(of.fp, ",");
        }
        fputc('\n', of.fp);
    }
    return ema_outfile_commit(&of, err);
}

static ema_status write_pairs_csv(const char *path, const ema_mac_result *r, ema_error *err)
{
    ema_outfile of;
    ema_status st = ema_outfile_open(&of, path, err);
    if (st)
        return st;
    fprintf(of.fp, "index_a,f_a_hz,index_b,f_b_hz,df_pct,mac,below_threshold,doublet\n");
    for (size_t p = 0; p < r->n_pairs; p++) {
        const ema_mac_pair *q = &r->pairs[p];
        fprintf(of.fp, "%d,%.6g,%d,%.6g,%.4f,%.6f,%d,%d\n", q->index_a, q->f_a_hz, q->index_b,
                q->f_b_hz, q->df_pct, isfinite(q->mac) ? q->mac : 0.0, q->below, q->doublet);
    }
    return ema_outfile_commit(&of, err);
}

/* Poles of every order with the configured estimator; the order is lowered while the band has
 * too few lines for it. */
static ema_status run_poles(const ema_frf_set *set, const ema_report_config *cfg,
                            ema_modal_config *mc, ema_stab_diagram **d, char *note, size_t cap,
                            ema_error *err)
{
    note[0] = '\0';
    if (cfg->method && strcmp(cfg->method, "plscf") == 0)
        snprintf(note, cap, "pLSCF is not part of this build: poles by LSCE. ");
    int asked = mc->order_max;
    ema_status st;
    for (;;) {
        st = ema_lsce_poles(set, mc, d, err);
        if (st != EMA_EINVAL || mc->order_max <= mc->order_min + 2 ||
            !strstr(ema_error_detail(err), "equations"))
            break;
        mc->order_max = mc->order_max * 3 / 4;
    }
    if (!st && mc->order_max != asked) {
        size_t l = strlen(note);
        snprintf(note + l, cap - l, "Highest model order lowered from %d to %d (too few lines "
                 "in the band). ", asked, mc->order_max);
    }
    return st;
}

static ema_status write_synth_errors(const char *path, const ema_frf_set *meas,
                                     const ema_frf_set *syn, const double *band, ema_error *err)
{
    ema_outfile of;
    ema_status st = ema_outfile_open(&of, path, err);
    if (st)
        return st;
    fprintf(of.fp, "frf,response,reference,error_pct,error_db,frac\n");
    for (size_t i = 0; i < meas->n_frf; i++) {
        double l2, frac;
        if ((st = ema_synth_error(meas, syn, i, band, &l2, &frac, err))) {
            ema_outfile_abort(&of);
            return st;
        }
        fprintf(of.fp, "%zu,%d,%d,%.4f,%.4f,%.6f\n", i + 1, meas->resp_node[i],
                meas->ref_node[i], 100 * l2, 20 * log10(l2 > 0 ? l2 : 1e-300), frac);
    }
    return ema_outfile_commit(&of, err);
}

static ema_status write_tire_fit(const char *dir, const ema_tire_measured *meas,
                                 const ema_tire_fit_result *r, ema_error *err)
{
    char path[PATH_CAP];
    ema_outfile of;
    join(path, sizeof path, dir, "tire-fit.csv");
    ema_status st = ema_outfile_open(&of, path, err);
    if (st)
        return st;
    fprintf(of.fp, "order,family,n,measured_hz,predicted_hz,predicted_std_hz,error_pct,fitted\n");
    for (size_t i = 0; i < meas->n_modes; i++) {
        const ema_tire_measured_mode *m = &meas->modes[i];
        fprintf(of.fp, "%d,%s,%d,%.6f,%.6f,%.6g,%.4f,%d\n", m->order,
                ema_tire_family_name(m->family), m->n, m->frequency_hz, r->predicted_hz[i],
                r->predicted_std_hz[i], r->error_pct[i], r->used[i]);
    }
    if ((st = ema_outfile_commit(&of, err)))
        return st;
    join(path, sizeof path, dir, "tire-fit-params.csv");
    if ((st = ema_outfile_open(&of, path, err)))
        return st;
    fprintf(of.fp, "parameter,unit,value,std_error,rel_std_error_pct\n");
    for (int j = 0; j < r->n_free; j++)
        fprintf(of.fp, "%s,%s,%.8g,%.6g,%.4f\n", ema_tire_fit_param_name(r->free_id[j]),
                ema_tire_fit_param_unit(r->free_id[j]), r->value[j], r->std_error[j],
                100 * r->rel_std_error[j]);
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
    join(path, sizeof path, dir, "tire-model.csv");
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
    join(path, sizeof path, dir, "tire-params.json");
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
    if (cfg->order_max < 2 || cfg->order_max > 2000)
        return ema_fail(err, EMA_EINVAL, "report: order_max = %d: expected 2..2000",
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
    ema_lsfd_result *fit = NULL;
    ema_mode_set *ms = NULL, *model = NULL, *model_band = NULL;
    ema_mac_result *mac = NULL, *xmac = NULL;
    ema_tire_measured *meas = NULL;
    ema_tire_fit_result *tf = NULL;
    double complex *lam = NULL;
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
    join(path, sizeof path, dir, "FRF.uff");
    if ((st = ema_uff_write_frf_set(path, set, 0, err)))
        goto done;
    join(path, sizeof path, dir, "frf-report.json");
    if ((st = write_frf_report(path, camp, rep, err)))
        goto done;
    snprintf(note, sizeof note, "%zu FRFs, %zu lines from %g Hz by %g Hz", set->n_frf,
             set->n_freq, set->f0_hz, set->df_hz);
    ema_report_log_add(log, "frf", 1, note, "FRF.uff frf-report.json", now_s() - t0);

    /* ---- modes ---- */
    t0 = now_s();
    progress(cfg, "modes", 0.4);
    ema_modal_config mc = ema_modal_config_default();
    mc.band_hz[0] = cfg->band_hz[0];
    mc.band_hz[1] = cfg->band_hz[1];
    mc.order_max = cfg->order_max;
    if (mc.order_min > mc.order_max)
        mc.order_min = mc.order_max;
    if ((st = run_poles(set, cfg, &mc, &d, note, sizeof note, err)))
        goto modal_fail;
    size_t n_sel = 0;
    if ((st = ema_stab_select(d, NULL, &lam, &n_sel, err)))
        goto modal_fail;
    progress(cfg, "modes", 0.55);
    if ((st = ema_lsfd_fit(set, mc.band_hz, lam, n_sel, 1, &fit, err)) ||
        (st = ema_modal_modes(set, fit, "lsce", &ms, err)))
        goto modal_fail;
    /* Family and wavenumber of each mode from its shape (tread DFT, sidewall phase). */
    int n_classified = 0;
    for (size_t k = 0; k < ms->n_modes; k++) {
        ema_tire_classification c;
        if (ema_tire_mode_classify(ms, k, 0, &c, &e2) == EMA_OK && c.n >= 0 &&
            c.family != EMA_TIRE_FAMILY_UNKNOWN) {
            ema_strlcpy(ms->modes[k].family, ema_tire_family_name(c.family),
                        sizeof ms->modes[k].family);
            ms->modes[k].n = c.n;
            n_classified++;
        }
    }
    join(path, sizeof path, dir, "stabilization.csv");
    if ((st = ema_stab_write_csv(d, path, err)))
        goto done;
    join(path, sizeof path, dir, "modes.json");
    if ((st = ema_modes_write(path, ms, err)))
        goto done;
    {
        size_t l = strlen(note);
        snprintf(note + l, sizeof note - l, "%zu modes (orders %d..%d, %zu poles); %d classified "
                 "into family and n", ms->n_modes, mc.order_min, mc.order_max, d->n_poles,
                 n_classified);
    }
    ema_report_log_add(log, "modes", 1, note, "modes.json stabilization.csv", now_s() - t0);

    /* ---- synthesis ---- */
    t0 = now_s();
    progress(cfg, "synth", 0.6);
    double band[2] = {ms->band_hz[0], ms->band_hz[1]};
    if ((st = ema_synth_frf(ms, NULL, set, fit->lower, fit->upper, &syn, &e2)) == EMA_OK) {
        join(path, sizeof path, dir, "synth.uff");
        if ((st = ema_uff_write_frf_set(path, syn, 0, err)))
            goto done;
        join(path, sizeof path, dir, "synth-errors.csv");
        if ((st = write_synth_errors(path, set, syn, band, err)))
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
        join(path, sizeof path, dir, "mac.csv");
        if ((st = write_mac_csv(path, ms, ms, mac, err)))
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
        join(path, sizeof path, dir, "");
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
            join(path, sizeof path, dir, "model-modes.json");
            if ((st = ema_modes_write(path, model_band, err)))
                goto done;
            join(path, sizeof path, dir, "mac-model.csv");
            if ((st = write_mac_csv(path, ms, model_band, xmac, err)))
                goto done;
            join(path, sizeof path, dir, "mac-model-pairs.csv");
            if ((st = write_pairs_csv(path, xmac, err)))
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
    free(lam);
    ema_tire_fit_result_free(tf);
    ema_tire_measured_free(meas);
    ema_mac_result_free(mac);
    ema_mac_result_free(xmac);
    ema_mode_set_free(model);
    ema_mode_set_free(model_band);
    ema_mode_set_free(ms);
    ema_lsfd_result_free(fit);
    ema_stab_diagram_free(d);
    ema_frf_set_free(syn);
    ema_frf_set_free(set);
    ema_frf_report_free(rep);
    ema_campaign_free(camp);
    return st;
}

/* ---------------------------------------------------------------------------------------------
 * Reading the stage files back.
 * ------------------------------------------------------------------------------------------- */

/* A CSV file as strings: a header and rows of cells (no quoting: the stage files have none). */
typedef struct csv {
    size_t n_rows, n_cols;
    char **head;   /* n_cols */
    char ***rows;  /* n_rows x n_cols (missing cells are "") */
    char *buf;
} csv;

static void csv_free(csv *c)
{
    if (!c)
        return;
    for (size_t r = 0; r < c->n_rows; r++)
        free(c->rows[r]);
    free(c->rows);
    free(c->head);
    free(c->buf);
    free(c);
}

static ema_status read_text(const char *path, char **out, size_t *len, ema_error *err)
{
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return ema_fail(err, EMA_EIO, "%s: cannot open: %s", path, strerror(errno));
    size_t cap = 1 << 16, n = 0;
    char *b = malloc(cap);
    while (b) {
        if (n + 1 >= cap) {
            char *nb = realloc(b, cap * 2);
            if (!nb) {
                free(b);
                b = NULL;
                break;
            }
            b = nb;
            cap *= 2;
        }
        size_t got = fread(b + n, 1, cap - n - 1, fp);
        n += got;
        if (got == 0)
            break;
    }
    int bad = ferror(fp);
    fclose(fp);
    if (!b)
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    if (bad) {
        free(b);
        return ema_fail(err, EMA_EIO, "%s: read error", path);
    }
    b[n] = '\0';
    *out = b;
    if (len)
        *len = n;
    return EMA_OK;
}

static size_t split(char *line, char **cells, size_t cap)
{
    size_t n = 0;
    for (char *p = line;;) {
        char *c = strchr(p, ',');
        if (n < cap)
            cells[n] = p;
        n++;
        if (!c)
            break;
        *c = '\0';
        p = c + 1;
    }
    return n;
}

static ema_status csv_read(const char *path, csv **out, ema_error *err)
{
    *out = NULL;
    csv *c = calloc(1, sizeof *c);
    if (!c)
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    ema_status st = read_text(path, &c->buf, NULL, err);
    if (st) {
        free(c);
        return st;
    }
    size_t n_lines = 0;
    for (char *p = c->buf; *p; p++)
        n_lines += *p == '\n';
    char **lines = ema_calloc(n_lines + 1, sizeof *lines);
    if (!lines) {
        csv_free(c);
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    }
    size_t nl = 0;
    for (char *p = c->buf; *p;) {
        char *e = strchr(p, '\n');
        if (e)
            *e = '\0';
        size_t l = strlen(p);
        if (l && p[l - 1] == '\r')
            p[l - 1] = '\0';
        if (*p)
            lines[nl++] = p;
        if (!e)
            break;
        p = e + 1;
    }
    if (nl == 0) {
        free(lines);
        csv_free(c);
        return ema_fail(err, EMA_EFORMAT, "%s: empty file", path);
    }
    size_t nc = 1;
    for (char *p = lines[0]; *p; p++)
        nc += *p == ',';
    c->n_cols = nc;
    c->head = ema_calloc(nc, sizeof *c->head);
    c->rows = ema_calloc(nl, sizeof *c->rows);
    if (!c->head || !c->rows) {
        free(lines);
        csv_free(c);
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    }
    split(lines[0], c->head, nc);
    for (size_t i = 1; i < nl; i++) {
        char **row = ema_calloc(nc, sizeof *row);
        if (!row) {
            free(lines);
            csv_free(c);
            return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
        }
        static char empty[1] = "";
        for (size_t j = 0; j < nc; j++)
            row[j] = empty;
        split(lines[i], row, nc);
        c->rows[c->n_rows++] = row;
    }
    free(lines);
    *out = c;
    return EMA_OK;
}

static int csv_col(const csv *c, const char *name)
{
    for (size_t j = 0; j < c->n_cols; j++)
        if (strcmp(c->head[j], name) == 0)
            return (int)j;
    return -1;
}

static double cell_num(const char *s)
{
    char *end;
    double v = strtod(s, &end);
    return end == s ? NAN : v;
}

static int file_exists(const char *dir, const char *name)
{
    char path[PATH_CAP];
    struct stat sb;
    join(path, sizeof path, dir, name);
    return stat(path, &sb) == 0 && S_ISREG(sb.st_mode);
}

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
    ema_status st = read_text(path, &b, NULL, err);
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
    join(svg, sizeof svg, dir, f);
    snprintf(f, sizeof f, "%s.png", name);
    join(png, sizeof png, dir, f);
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
 * Plots drawn from the stage files.
 * ------------------------------------------------------------------------------------------- */

typedef struct frf_plot {
    const ema_frf_set *meas, *syn;
    size_t i;           /* FRF index (same in both sets) */
    const char *unit;   /* "(m/s^2)/N" */
    char title[160];
} frf_plot;

static ema_status draw_frf(const char *path, void *vctx, ema_error *err)
{
    frf_plot *c = vctx;
    const ema_frf_set *m = c->meas;
    size_t n = m->n_freq;
    double *buf = ema_calloc(n * 6, sizeof *buf);
    if (!buf)
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    double *fx = buf, *mdb = buf + n, *mph = buf + 2 * n, *sdb = buf + 3 * n, *sph = buf + 4 * n,
           *coh = buf + 5 * n;
    for (size_t k = 0; k < n; k++) {
        double complex h = m->h[k + c->i * n];
        fx[k] = ema_frf_set_freq(m, k);
        mdb[k] = cabs(h) > 0 ? 20 * log10(cabs(h)) : NAN;
        mph[k] = carg(h) * 180 / M_PI;
        coh[k] = m->coherence ? m->coherence[k + c->i * n] : NAN;
        if (c->syn) {
            double complex s = c->syn->h[k + c->i * n];
            sdb[k] = cabs(s) > 0 ? 20 * log10(cabs(s)) : NAN;
            sph[k] = carg(s) * 180 / M_PI;
        }
    }
    ema_plot_series s1[2], s2[2], s3[1];
    memset(s1, 0, sizeof s1);
    memset(s2, 0, sizeof s2);
    memset(s3, 0, sizeof s3);
    s1[0] = (ema_plot_series){fx, mdb, n, "measured", EMA_PLOT_LINE, 1, 0, 0, 0};
    s1[1] = (ema_plot_series){fx, sdb, c->syn ? n : 0, "synthesised from the modes",
                              EMA_PLOT_LINE, 2, 0, 0, 1};
    s2[0] = (ema_plot_series){fx, mph, n, NULL, EMA_PLOT_LINE, 1, 0, 0, 0};
    s2[1] = (ema_plot_series){fx, sph, c->syn ? n : 0, NULL, EMA_PLOT_LINE, 2, 0, 0, 1};
    s3[0] = (ema_plot_series){fx, coh, m->coherence ? n : 0, NULL, EMA_PLOT_LINE, 3, 0, 0, 0};
    char ylab[96];
    snprintf(ylab, sizeof ylab, "Magnitude (dB re 1 %s)", c->unit);
    double x0 = fx[0], x1 = fx[n - 1];
    ema_plot_panel p[3];
    memset(p, 0, sizeof p);
    p[0] = (ema_plot_panel){c->title, NULL, ylab, NULL, 0, 0, 0, 0, x0, x1, NAN, NAN, NAN, NAN,
                            s1, 2, 2.0};
    p[1] = (ema_plot_panel){NULL, NULL, "Phase (deg)", NULL, 0, 0, 0, 0, x0, x1, -180, 180, NAN,
                            NAN, s2, 2, 1.1};
    p[2] = (ema_plot_panel){NULL, "Frequency (Hz)", "Coherence (-)", NULL, 0, 0, 0, 0, x0, x1,
                            0, 1.02, NAN, NAN, s3, 1, 0.9};
    ema_status st = ema_plot_panels(path, p, 3, 1100, 820, err);
    free(buf);
    return st;
}

typedef struct stab_plot {
    const csv *poles;
    const ema_frf_set *set;
    const ema_mode_set *ms;
} stab_plot;

static ema_status draw_stab(const char *path, void *vctx, ema_error *err)
{
    stab_plot *c = vctx;
    const csv *t = c->poles;
    int co = csv_col(t, "order"), cf = csv_col(t, "frequency_hz"), cc = csv_col(t, "class");
    if (co < 0 || cf < 0 || cc < 0)
        return ema_fail(err, EMA_EFORMAT, "stabilization.csv: expected columns order, "
                        "frequency_hz, class");
    size_t np = t->n_rows, n = c->set->n_freq, nm = c->ms->n_modes;
    double *px = ema_calloc(np + 1, sizeof *px), *py = ema_calloc(np + 1, sizeof *py);
    double *fx = ema_calloc(n, sizeof *fx), *mif = ema_calloc(n, sizeof *mif);
    double *mx = ema_calloc(2 * nm + 1, sizeof *mx), *my = ema_calloc(2 * nm + 1, sizeof *my);
    ema_plot_series *ser = ema_calloc(5 + nm, sizeof *ser);
    ema_status st = EMA_OK;
    if (!px || !py || !fx || !mif || !mx || !my || !ser) {
        st = ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
        goto done;
    }
    static const char *const names[] = {"new", "freq", "freq+damp", "stable"};
    static const char *const labels[] = {"new pole", "frequency stable",
                                         "frequency + damping stable", "stable (f, zeta, MAC)"};
    static const int markers[] = {EMA_PLOT_MARKER_DOT, EMA_PLOT_MARKER_CROSS,
                                  EMA_PLOT_MARKER_PLUS, EMA_PLOT_MARKER_CIRCLE};
    static const int colors[] = {7, 1, 2, 4};
    size_t start[5] = {0}, k = 0;
    double omax = 1;
    for (int cls = 0; cls < 4; cls++) {
        start[cls] = k;
        for (size_t i = 0; i < np; i++)
            if (strcmp(t->rows[i][cc], names[cls]) == 0) {
                px[k] = cell_num(t->rows[i][cf]);
                py[k] = cell_num(t->rows[i][co]);
                if (py[k] > omax)
                    omax = py[k];
                k++;
            }
    }
    start[4] = k;
    for (int cls = 0; cls < 4; cls++)
        ser[cls] = (ema_plot_series){px + start[cls], py + start[cls], start[cls + 1] - start[cls],
                                     labels[cls], EMA_PLOT_MARKERS, colors[cls], markers[cls], 0,
                                     0};
    for (size_t j = 0; j < n; j++) {
        fx[j] = ema_frf_set_freq(c->set, j);
        for (size_t i = 0; i < c->set->n_frf; i++)
            mif[j] += cabs(c->set->h[j + i * n]);
    }
    ser[4] = (ema_plot_series){fx, mif, n, "sum of |H| (right axis)", EMA_PLOT_LINE, 0, 0, 1, 0};
    for (size_t r = 0; r < nm; r++) {
        mx[2 * r] = mx[2 * r + 1] = c->ms->modes[r].frequency_hz;
        my[2 * r] = 0;
        my[2 * r + 1] = omax + 1;
        ser[5 + r] = (ema_plot_series){mx + 2 * r, my + 2 * r, 2, r == 0 ? "selected mode" : NULL,
                                       EMA_PLOT_LINE, 3, 0, 0, 1};
    }
    ema_plot_panel pan;
    memset(&pan, 0, sizeof pan);
    pan.title = "Stabilization diagram";
    pan.xlabel = "Frequency (Hz)";
    pan.ylabel = "Model order (-)";
    pan.y2label = "Sum of |H| over the FRFs (FRF unit)";
    pan.y2log = 1;
    pan.xmin = c->ms->band_hz[0];
    pan.xmax = c->ms->band_hz[1];
    if (!(pan.xmax > pan.xmin))
        pan.xmin = pan.xmax = NAN;
    pan.ymin = 0;
    pan.ymax = omax + 1;
    pan.y2min = pan.y2max = NAN;
    pan.series = ser;
    pan.n_series = 5 + nm;
    st = ema_plot_panels(path, &pan, 1, 1200, 720, err);
done:
    free(px), free(py), free(fx), free(mif), free(mx), free(my), free(ser);
    return st;
}

/* The mode shape of a ring: tread and sidewall radial DOFs at their angles. */
typedef struct ring_plot {
    const ema_mode_set *ms;
    size_t k;
    double radius_m;
    char title[160];
} ring_plot;

typedef struct ang_val {
    double a, u;
} ang_val;

static int cmp_ang(const void *x, const void *y)
{
    const ang_val *p = x, *q = y;
    return (p->a > q->a) - (p->a < q->a);
}

static ema_status draw_ring(const char *path, void *vctx, ema_error *err)
{
    ring_plot *c = vctx;
    const ema_mode_set *ms = c->ms;
    const ema_mode *md = &ms->modes[c->k];
    size_t nd = ms->n_dof;
    /* The most real form of the shape: rotate by the phase that maximises sum Re(v)^2. */
    double complex s2 = 0;
    for (size_t j = 0; j < nd; j++)
        s2 += md->shape[j] * md->shape[j];
    double complex rot = cexp(-0.5 * I * carg(s2));
    ang_val *tr = ema_calloc(nd + 1, sizeof *tr), *sw = ema_calloc(nd + 1, sizeof *sw);
    const int NC = 181;
    double *buf = ema_calloc((size_t)(6 * NC) + 4 * (nd + 1), sizeof *buf);
    ema_status st = EMA_OK;
    if (!tr || !sw || !buf) {
        st = ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
        goto done;
    }
    size_t nt = 0, ns = 0;
    double umax = 0;
    for (size_t j = 0; j < nd; j++) {
        const ema_point *p = ema_mode_set_point(ms, ms->dof_node[j]);
        int dir = ms->dof_dir[j];
        if (!p || !isfinite(p->angle_deg) || (dir != EMA_DIR_RADIAL && dir != -EMA_DIR_RADIAL))
            continue;
        double u = creal(md->shape[j] * rot) * (dir < 0 ? -1 : 1);
        ang_val v = {fmod(fmod(p->angle_deg, 360) + 360, 360) * M_PI / 180, u};
        if (strcmp(p->part, "tread") == 0)
            tr[nt++] = v;
        else if (strcmp(p->part, "sidewall") == 0)
            sw[ns++] = v;
        else
            continue;
        if (fabs(u) > umax)
            umax = fabs(u);
    }
    qsort(tr, nt, sizeof *tr, cmp_ang);
    qsort(sw, ns, sizeof *sw, cmp_ang);
    double R = c->radius_m, Rs = 0.72 * R, Rr = 0.48 * R;
    double sc = umax > 0 ? 0.22 * R / umax : 0;
    double *cx = buf, *cy = cx + NC, *sx = cy + NC, *sy = sx + NC, *rx = sy + NC, *ry = rx + NC;
    double *tx = ry + NC, *ty = tx + nd + 1, *wx = ty + nd + 1, *wy = wx + nd + 1;
    for (int i = 0; i < NC; i++) {
        double a = 2 * M_PI * i / (NC - 1);
        cx[i] = R * cos(a), cy[i] = R * sin(a);
        sx[i] = Rs * cos(a), sy[i] = Rs * sin(a);
        rx[i] = Rr * cos(a), ry[i] = Rr * sin(a);
    }
    for (size_t i = 0; i < nt; i++) {
        double r = R + sc * tr[i].u;
        tx[i] = r * cos(tr[i].a), ty[i] = r * sin(tr[i].a);
    }
    if (nt > 2)
        tx[nt] = tx[0], ty[nt] = ty[0];
    for (size_t i = 0; i < ns; i++) {
        double r = Rs + sc * sw[i].u;
        wx[i] = r * cos(sw[i].a), wy[i] = r * sin(sw[i].a);
    }
    if (ns > 2)
        wx[ns] = wx[0], wy[ns] = wy[0];
    ema_plot_series ser[5];
    memset(ser, 0, sizeof ser);
    ser[0] = (ema_plot_series){cx, cy, (size_t)NC, "undeformed", EMA_PLOT_LINE, 7, 0, 0, 1};
    ser[1] = (ema_plot_series){sx, sy, (size_t)NC, NULL, EMA_PLOT_LINE, 7, 0, 0, 1};
    ser[2] = (ema_plot_series){rx, ry, (size_t)NC, NULL, EMA_PLOT_LINE, 0, 0, 0, 0};
    ser[3] = (ema_plot_series){tx, ty, nt > 2 ? nt + 1 : nt, "tread", EMA_PLOT_LINE_MARKERS, 1,
                               EMA_PLOT_MARKER_CIRCLE, 0, 0};
    ser[4] = (ema_plot_series){wx, wy, ns > 2 ? ns + 1 : ns, ns ? "sidewall" : NULL,
                               ns > 2 ? EMA_PLOT_LINE_MARKERS : EMA_PLOT_MARKERS, 2,
                               EMA_PLOT_MARKER_SQUARE, 0, 0};
    ema_plot_panel pan;
    memset(&pan, 0, sizeof pan);
    pan.title = c->title;
    pan.xlabel = "x (m)";
    pan.ylabel = "y (m)";
    pan.equal_aspect = 1;
    double L = 1.3 * R;
    pan.xmin = -L, pan.xmax = L, pan.ymin = -L, pan.ymax = L;
    pan.y2min = pan.y2max = NAN;
    pan.series = ser;
    pan.n_series = 5;
    st = ema_plot_panels(path, &pan, 1, 520, 560, err);
done:
    free(tr), free(sw), free(buf);
    return st;
}

typedef struct heat_plot {
    const csv *t;
    const char *title, *xlabel, *ylabel;
    size_t n_cols;       /* columns shown: col[0..n_cols) (0-based among the value columns), */
    const size_t *col;   /* or all of them when col is NULL */
} heat_plot;

static ema_status draw_heat(const char *path, void *vctx, ema_error *err)
{
    heat_plot *c = vctx;
    size_t nr = c->t->n_rows, nc = c->col ? c->n_cols : c->t->n_cols - 1;
    double *v = ema_calloc(nr * nc + 1, sizeof *v);
    const char **rl = ema_calloc(nr + 1, sizeof *rl), **cl = ema_calloc(nc + 1, sizeof *cl);
    char (*rb)[40] = ema_calloc(nr + 1, sizeof *rb), (*cb)[40] = ema_calloc(nc + 1, sizeof *cb);
    ema_status st;
    if (!v || !rl || !cl || !rb || !cb) {
        st = ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
        goto done;
    }
    for (size_t i = 0; i < nr; i++) {
        snprintf(rb[i], sizeof rb[i], "%zu: %.1f Hz", i + 1, cell_num(c->t->rows[i][0]));
        rl[i] = rb[i];
        for (size_t j = 0; j < nc; j++)
            v[i + j * nr] = cell_num(c->t->rows[i][(c->col ? c->col[j] : j) + 1]);
    }
    for (size_t j = 0; j < nc; j++) {
        snprintf(cb[j], sizeof cb[j], "%.1f",
                 cell_num(c->t->head[(c->col ? c->col[j] : j) + 1]));
        cl[j] = cb[j];
    }
    st = ema_plot_heatmap(path, c->title, v, nr, nc, rl, cl, c->xlabel, c->ylabel, 1, 0, 0, err);
done:
    free(v), free(rl), free(cl), free(rb), free(cb);
    return st;
}

typedef struct tire_plot {
    const csv *fit, *model;
} tire_plot;

static ema_status draw_tire(const char *path, void *vctx, ema_error *err)
{
    tire_plot *c = vctx;
    const csv *f = c->fit, *m = c->model;
    int cfam = csv_col(f, "family"), cn = csv_col(f, "n"), cm = csv_col(f, "measured_hz");
    int mn = csv_col(m, "n"), ms = csv_col(m, "f_same_hz"), mo = csv_col(m, "f_opposite_hz");
    if (cfam < 0 || cn < 0 || cm < 0 || mn < 0 || ms < 0 || mo < 0)
        return ema_fail(err, EMA_EFORMAT, "tire-fit.csv / tire-model.csv: unexpected columns");
    size_t nf = f->n_rows, nm = m->n_rows;
    double *b = ema_calloc(4 * nf + 3 * nm + 4, sizeof *b);
    if (!b)
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    double *sx = b, *sy = sx + nf, *ox = sy + nf, *oy = ox + nf, *x = oy + nf, *ys = x + nm,
           *yo = ys + nm;
    size_t ns = 0, no = 0;
    for (size_t i = 0; i < nf; i++) {
        int same = strcmp(f->rows[i][cfam], "same-direction") == 0;
        double n = cell_num(f->rows[i][cn]), hz = cell_num(f->rows[i][cm]);
        if (same)
            sx[ns] = n, sy[ns++] = hz;
        else
            ox[no] = n, oy[no++] = hz;
    }
    for (size_t i = 0; i < nm; i++) {
        x[i] = cell_num(m->rows[i][mn]);
        ys[i] = cell_num(m->rows[i][ms]);
        yo[i] = cell_num(m->rows[i][mo]);
    }
    ema_plot_series ser[4];
    memset(ser, 0, sizeof ser);
    ser[0] = (ema_plot_series){x, ys, nm, "model, same-direction", EMA_PLOT_LINE, 1, 0, 0, 0};
    ser[1] = (ema_plot_series){x, yo, nm, "model, opposite-direction", EMA_PLOT_LINE, 2, 0, 0, 1};
    ser[2] = (ema_plot_series){sx, sy, ns, "measured, same-direction", EMA_PLOT_MARKERS, 1,
                               EMA_PLOT_MARKER_CIRCLE, 0, 0};
    ser[3] = (ema_plot_series){ox, oy, no, "measured, opposite-direction", EMA_PLOT_MARKERS, 2,
                               EMA_PLOT_MARKER_SQUARE, 0, 0};
    ema_plot_panel pan;
    memset(&pan, 0, sizeof pan);
    pan.title = "Tire model against the test";
    pan.xlabel = "Circumferential wavenumber n (-)";
    pan.ylabel = "Natural frequency (Hz)";
    pan.xmin = -0.3;
    pan.xmax = nm ? x[nm - 1] + 0.3 : NAN;
    pan.ymin = pan.ymax = pan.y2min = pan.y2max = NAN;
    pan.series = ser;
    pan.n_series = 4;
    ema_status st = ema_plot_panels(path, &pan, 1, 1000, 620, err);
    free(b);
    return st;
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
        fmt(b, sizeof b, keys[k][2], json_number_value(json_object_get(fr, keys[k][0])));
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
        int ce = csv_col(serr, "error_pct"), cf = csv_col(serr, "frac");
        double worst = 0, sum = 0;
        for (size_t i = 0; i < serr->n_rows && ce >= 0; i++) {
            double e = cell_num(serr->rows[i][ce]);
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
        if (serr && i < serr->n_rows && csv_col(serr, "error_pct") >= 0)
            snprintf(ebuf, sizeof ebuf, "; synthesis error %s %%, FRAC %s",
                     serr->rows[i][csv_col(serr, "error_pct")],
                     csv_col(serr, "frac") >= 0 ? serr->rows[i][csv_col(serr, "frac")] : "-");
        snprintf(cap, sizeof cap, "%s (%s, FRF.uff%s): magnitude and phase, measured (solid) "
                 "and synthesised (dashed), coherence below%s.", c.title,
                 ema_frf_type_name(meas->type), syn ? ", synth.uff" : "", ebuf);
        ema_status st = figure(fp, dir, name, cap, "wide", draw_frf, &c, err);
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
        ema_status st = figure(fp, dir, name, cap, "ring", draw_ring, &c, err);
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
    join(path, sizeof path, dir, "mac.csv");
    if (file_exists(dir, "mac.csv")) {
        if ((st = csv_read(path, &t, err)))
            return st;
        heat_plot h = {t, "AutoMAC of the identified modes", "Mode (Hz)", "Mode", 0, NULL};
        st = figure(fp, dir, "mac", "AutoMAC of the identified modes (mac.csv): off-diagonal "
                    "values near 0 mean distinct shapes on the measured DOFs.", "wide", draw_heat,
                    &h, err);
        csv_free(t);
        if (st)
            return st;
    } else {
        note_box(fp, "AutoMAC not available (mac stage skipped).");
    }
    if (!file_exists(dir, "mac-model.csv")) {
        note_box(fp, "Model against test MAC not available: no fitted tire model.");
        return EMA_OK;
    }
    csv *pt = NULL;
    join(path, sizeof path, dir, "mac-model-pairs.csv");
    if (!file_exists(dir, "mac-model-pairs.csv"))
        return ema_fail(err, EMA_EIO, "%s: missing (mac-model.csv is there)", path);
    if ((st = csv_read(path, &pt, err)))
        return st;
    join(path, sizeof path, dir, "mac-model.csv");
    if ((st = csv_read(path, &t, err))) {
        csv_free(pt);
        return st;
    }
    int c[6] = {csv_col(pt, "index_a"), csv_col(pt, "f_a_hz"), csv_col(pt, "index_b"),
                csv_col(pt, "f_b_hz"), csv_col(pt, "df_pct"), csv_col(pt, "mac")};
    int cb = csv_col(pt, "below_threshold");
    for (int k = 0; k < 6; k++)
        if (c[k] < 0) {
            csv_free(t);
            csv_free(pt);
            return ema_fail(err, EMA_EFORMAT, "%s/mac-model-pairs.csv: unexpected columns", dir);
        }
    /* The heatmap shows the model modes paired with test modes, in the order of the pairs. */
    size_t *cols = ema_calloc(pt->n_rows + 1, sizeof *cols), nsel = 0;
    if (!cols) {
        csv_free(t);
        csv_free(pt);
        return ema_fail(err, EMA_ENOMEM, "out of memory");
    }
    for (size_t i = 0; i < pt->n_rows; i++) {
        double b = cell_num(pt->rows[i][c[2]]);
        if (b >= 1 && b <= (double)(t->n_cols - 1))
            cols[nsel++] = (size_t)b - 1;
    }
    heat_plot h = {t, "MAC: test modes (rows) against their paired model modes (columns)",
                   "Paired model mode (Hz)", "Test mode", nsel, cols};
    char cap[300];
    snprintf(cap, sizeof cap, "MAC of the identified modes against the fitted tire model's "
             "modes (mac-model.csv: %zu model modes in the band); the columns are the model "
             "modes of the one-to-one pairing (mac-model-pairs.csv).", t->n_cols - 1);
    st = figure(fp, dir, "mac-model", cap, "wide", draw_heat, &h, err);
    free(cols);
    csv_free(t);
    t = pt;
    if (st) {
        csv_free(t);
        return st;
    }
    fputs("<h3>Pairs (one-to-one, maximum total MAC)</h3>\n<table id=\"mac-pairs\"><tr><th>test "
          "mode</th><th>test (Hz)</th><th>model mode</th><th>model (Hz)</th><th>difference "
          "(%)</th><th>MAC (-)</th></tr>\n", fp);
    for (size_t i = 0; i < t->n_rows; i++) {
        char **r = t->rows[i];
        int low = cb >= 0 && strcmp(r[cb], "1") == 0;
        fprintf(fp, "<tr class=\"pair\"><td>%s</td>", r[c[0]]);
        td_num(fp, "%.3f", cell_num(r[c[1]]));
        fprintf(fp, "<td>%s</td>", r[c[2]]);
        td_num(fp, "%.3f", cell_num(r[c[3]]));
        td_num(fp, "%+.2f", cell_num(r[c[4]]));
        char b[32];
        fmt(b, sizeof b, "%.3f", cell_num(r[c[5]]));
        fprintf(fp, "<td%s>%s</td></tr>\n", low ? " class=\"bad\"" : "", b);
    }
    fputs("</table>\n", fp);
    csv_free(t);
    return EMA_OK;
}

static ema_status sec_tire(FILE *fp, const char *dir, ema_error *err)
{
    fputs("<h2 id=\"tire\">Tire model against the test</h2>\n", fp);
    if (!file_exists(dir, "tire-fit.csv") || !file_exists(dir, "tire-model.csv")) {
        note_box(fp, "Tire model fit not available (stage skipped, see the run log).");
        return EMA_OK;
    }
    char path[PATH_CAP];
    csv *f = NULL, *m = NULL, *p = NULL;
    ema_status st;
    join(path, sizeof path, dir, "tire-fit.csv");
    if ((st = csv_read(path, &f, err)))
        return st;
    join(path, sizeof path, dir, "tire-model.csv");
    if ((st = csv_read(path, &m, err)))
        goto done;
    tire_plot tp = {f, m};
    if ((st = figure(fp, dir, "tire-model", "Natural frequency against wavenumber: measured "
                     "modes (markers, tire-fit.csv) and the fitted model's two branches "
                     "(lines, tire-model.csv).", "wide", draw_tire, &tp, err)))
        goto done;
    join(path, sizeof path, dir, "tire-fit-params.csv");
    if (file_exists(dir, "tire-fit-params.csv")) {
        if ((st = csv_read(path, &p, err)))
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
                esc(fp, !v[0] ? "" : isfinite(cell_num(v)) ? v : "-");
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
        if ((c[k] = csv_col(f, cols[k])) < 0) {
            st = ema_fail(err, EMA_EFORMAT, "%s/tire-fit.csv: missing column %s", dir, cols[k]);
            goto done;
        }
    fputs("<h3>Measured and predicted frequencies (tire-fit.csv)</h3>\n<table id=\"tire-table\">"
          "<tr><th>mode</th><th class=\"l\">family</th><th>n</th><th>measured (Hz)</th>"
          "<th>model (Hz)</th><th>model std (Hz)</th><th>error (%)</th><th class=\"l\">fitted"
          "</th></tr>\n", fp);
    for (size_t i = 0; i < f->n_rows; i++) {
        char **r = f->rows[i];
        double e = cell_num(r[c[6]]);
        fprintf(fp, "<tr><td>%s</td><td class=\"l\">", r[c[0]]);
        esc(fp, r[c[1]]);
        fprintf(fp, "</td><td>%s</td>", r[c[2]]);
        td_num(fp, "%.3f", cell_num(r[c[3]]));
        td_num(fp, "%.3f", cell_num(r[c[4]]));
        td_num(fp, "%.3f", cell_num(r[c[5]]));
        char b[32];
        fmt(b, sizeof b, "%+.2f", e);
        fprintf(fp, "<td%s>%s</td><td class=\"l\">%s</td></tr>\n",
                fabs(e) > 5 ? " class=\"bad\"" : "", b, strcmp(r[c[7]], "1") == 0 ? "yes" : "");
    }
    fputs("</table>\n<p>Errors beyond &plusmn;5 % are in red.</p>\n", fp);
done:
    csv_free(f);
    csv_free(m);
    csv_free(p);
    return st;
}

static void json_num_td(FILE *fp, json_t *o, const char *key, const char *f)
{
    json_t *v = json_object_get(o, key);
    td_num(fp, f, json_is_number(v) ? json_number_value(v) : NAN);
}

typedef struct diag_plot {
    json_t *modes;
} diag_plot;

static ema_status draw_diag(const char *path, void *vctx, ema_error *err)
{
    diag_plot *c = vctx;
    size_t n = json_array_size(c->modes);
    double *b = ema_calloc(3 * n + 1, sizeof *b);
    if (!b)
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    double *x = b, *e0 = b + n, *e1 = b + 2 * n;
    const char *ext = NULL;
    for (size_t i = 0; i < n; i++) {
        json_t *o = json_array_get(c->modes, i), *v;
        x[i] = json_number_value(json_object_get(o, "order"));
        v = json_object_get(o, "baseline_error_pct");
        e0[i] = json_is_number(v) ? json_number_value(v) : NAN;
        v = json_object_get(o, "extension_error_pct");
        e1[i] = json_is_number(v) ? json_number_value(v) : NAN;
        if (!ext)
            ext = json_string_value(json_object_get(o, "extension"));
    }
    char lab[96];
    snprintf(lab, sizeof lab, "extension: %s", ext ? ext : "-");
    ema_plot_series ser[2];
    memset(ser, 0, sizeof ser);
    ser[0] = (ema_plot_series){x, e0, n, "baseline (the paper's model)", EMA_PLOT_LINE_MARKERS,
                               3, EMA_PLOT_MARKER_CIRCLE, 0, 0};
    ser[1] = (ema_plot_series){x, e1, n, lab, EMA_PLOT_LINE_MARKERS, 1, EMA_PLOT_MARKER_SQUARE,
                               0, 1};
    ema_plot_panel pan;
    memset(&pan, 0, sizeof pan);
    pan.title = "Frequency error per measured mode";
    pan.xlabel = "Measured mode (order)";
    pan.ylabel = "Model - measured (%)";
    pan.xmin = pan.xmax = pan.ymin = pan.ymax = pan.y2min = pan.y2max = NAN;
    pan.series = ser;
    pan.n_series = 2;
    ema_status st = ema_plot_panels(path, &pan, 1, 1000, 520, err);
    free(b);
    return st;
}

static ema_status sec_diagnosis(FILE *fp, const char *dir, ema_error *err)
{
    fputs("<h2 id=\"diagnosis\">Diagnosis</h2>\n", fp);
    if (!file_exists(dir, "diagnosis.json")) {
        note_box(fp, "Diagnosis not available: the diagnose stage is not part of this build or "
                     "was skipped (see the run log).");
        return EMA_OK;
    }
    char path[PATH_CAP];
    join(path, sizeof path, dir, "diagnosis.json");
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
        json_num_td(fp, base, "n_params", "%.0f");
        json_num_td(fp, base, "rms_error_pct", "%.4g");
        json_num_td(fp, base, "max_error_pct", "%.4g");
        json_num_td(fp, base, "aicc", "%.4g");
        json_num_td(fp, base, "bic", "%.4g");
        json_num_td(fp, base, "cv_rms_error_pct", "%.4g");
        fputs("</tr>\n", fp);
    }
    for (size_t i = 0; i < json_array_size(cands); i++) {
        json_t *o = json_array_get(cands, i);
        fputs("<tr><td class=\"l\">", fp);
        esc(fp, json_string_value(json_object_get(o, "name")));
        fputs("</td>", fp);
        json_num_td(fp, o, "n_params", "%.0f");
        json_num_td(fp, o, "rms_error_pct", "%.4g");
        json_num_td(fp, o, "max_error_pct", "%.4g");
        json_num_td(fp, o, "aicc", "%.4g");
        json_num_td(fp, o, "bic", "%.4g");
        json_num_td(fp, o, "cv_rms_error_pct", "%.4g");
        fputs("</tr>\n", fp);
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
                         draw_diag, &dp, err))) {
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
    join(path, sizeof path, dir, "frf-report.json");
    if ((st = ema_json_load(path, &fr, err)))
        goto done;
    join(path, sizeof path, dir, "FRF.uff");
    if ((st = ema_uff_read_frf_set(path, &meas, err)) ||
        (st = ema_frf_set_set_points(meas, camp->points, camp->n_points, err)))
        goto done;
    if (file_exists(dir, "synth.uff")) {
        join(path, sizeof path, dir, "synth.uff");
        if ((st = ema_uff_read_frf_set(path, &syn, err)))
            goto done;
        if (syn->n_frf != meas->n_frf || syn->n_freq != meas->n_freq) {
            st = ema_fail(err, EMA_EDIM, "%s: %zu FRFs of %zu lines, FRF.uff has %zu of %zu",
                          path, syn->n_frf, syn->n_freq, meas->n_frf, meas->n_freq);
            goto done;
        }
    }
    if (file_exists(dir, "synth-errors.csv")) {
        join(path, sizeof path, dir, "synth-errors.csv");
        if ((st = csv_read(path, &serr, err)))
            goto done;
    }
    join(path, sizeof path, dir, "modes.json");
    if ((st = ema_modes_read(path, &ms, err)))
        goto done;
    join(path, sizeof path, dir, "stabilization.csv");
    if ((st = csv_read(path, &stab, err)))
        goto done;
    double R;
    ema_tire_params tp;
    ema_tire_params_default(&tp);
    join(path, sizeof path, dir, "tire-params.json");
    if (file_exists(dir, "tire-params.json") && (st = ema_tire_params_read(path, &tp, err)))
        goto done;
    R = tp.belt_radius_m;

    join(path, sizeof path, dir, "index.html");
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
    stab_plot sp = {stab, meas, ms};
    if ((st = figure(fp, dir, "stabilization", "Poles of every model order by class "
                     "(stabilization.csv) over the sum of |H| of all FRFs; vertical dashed "
                     "lines: the selected modes (modes.json).", "wide", draw_stab, &sp, err)) ||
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
    csv_free(stab);
    csv_free(serr);
    ema_mode_set_free(ms);
    ema_frf_set_free(meas);
    ema_frf_set_free(syn);
    json_decref(fr);
    ema_campaign_free(camp);
    return st;
}
