/* Spectral estimation of FRFs from hammer hits, and the campaign run. */
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "ema/frf.h"
#include "ema/recording.h"
#include "ema/window.h"
#include "fftw_private.h"
#include "internal.h"

struct ema_frf_estimator {
    ema_frf_config cfg;
    int *diff_order;
    size_t n_half;          /* block_len / 2 + 1 */
    size_t k0, n_lines;     /* kept lines */
    double *wf, *we;        /* force window (incl. exponential), exponential window */
    double *tbuf;           /* block_len real samples */
    fftw_complex *fbuf;     /* n_half spectrum */
    fftw_plan plan;
    double complex *F;      /* n_lines force spectrum of the current hit */
    double complex *X;      /* n_lines x n_resp responses of the current hit */
    double *gff;            /* n_lines */
    double complex *gxf;    /* n_lines x n_resp */
    double *gxx;            /* n_lines x n_resp */
    size_t count;
};

void ema_frf_config_default(ema_frf_config *cfg, double fs_hz, size_t block_len, size_t n_resp)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->fs_hz = fs_hz;
    cfg->block_len = block_len;
    cfg->n_resp = n_resp;
    cfg->band_lo_hz = 0.0;
    cfg->band_hi_hz = fs_hz / 2.0;
    cfg->force_flat = block_len;
    cfg->force_taper = 0;
}

void ema_frf_estimator_destroy(ema_frf_estimator *e)
{
    if (!e)
        return;
    if (e->plan) {
        ema_fftw_lock();
        fftw_destroy_plan(e->plan);
        ema_fftw_unlock();
    }
    fftw_free(e->tbuf);
    fftw_free(e->fbuf);
    free(e->diff_order);
    free(e->wf);
    free(e->we);
    free(e->F);
    free(e->X);
    free(e->gff);
    free(e->gxf);
    free(e->gxx);
    free(e);
}

/* sums_only: only the running sums (for averaging over several estimators' hits), no plan or
 * window buffers; such an estimator cannot take pushes. */
static ema_status estimator_create(ema_frf_estimator **out, const ema_frf_config *cfg,
                                   int sums_only, ema_error *err)
{
    *out = NULL;
    if (!(cfg->fs_hz > 0) || cfg->block_len < 16 || cfg->n_resp < 1 || cfg->n_resp > 4096)
        return ema_fail(err, EMA_EINVAL,
                        "estimator: fs_hz = %g, block_len = %zu, n_resp = %zu: expected fs_hz > 0, "
                        "block_len >= 16, 1 <= n_resp <= 4096",
                        cfg->fs_hz, cfg->block_len, cfg->n_resp);
    if (cfg->block_len > ((size_t)1 << 30))
        return ema_fail(err, EMA_EINVAL, "estimator: block of %zu frames is too long",
                        cfg->block_len);
    double nyq = cfg->fs_hz / 2.0;
    if (!(cfg->band_lo_hz >= 0) || !(cfg->band_hi_hz > cfg->band_lo_hz))
        return ema_fail(err, EMA_EINVAL, "band [%g, %g] Hz: expected 0 <= low < high",
                        cfg->band_lo_hz, cfg->band_hi_hz);
    if (cfg->band_hi_hz > nyq * (1 + 1e-12))
        return ema_fail(err, EMA_EINVAL, "band [%g, %g] Hz: above the Nyquist frequency %g Hz",
                        cfg->band_lo_hz, cfg->band_hi_hz, nyq);
    ema_frf_estimator *e = ema_calloc(1, sizeof *e);
    if (!e)
        return ema_fail(err, EMA_ENOMEM, "estimator: out of memory");
    e->cfg = *cfg;
    size_t n = cfg->block_len, nr = cfg->n_resp;
    e->n_half = n / 2 + 1;
    double df = cfg->fs_hz / (double)n;
    size_t klo = (size_t)ceil(cfg->band_lo_hz / df - 1e-9);
    size_t khi = (size_t)floor(cfg->band_hi_hz / df + 1e-9);
    if (khi > e->n_half - 1)
        khi = e->n_half - 1;
    if (klo > khi) {
        free(e);
        return ema_fail(err, EMA_EINVAL, "band [%g, %g] Hz holds no line of spacing %g Hz",
                        cfg->band_lo_hz, cfg->band_hi_hz, df);
    }
    e->k0 = klo;
    e->n_lines = khi - klo + 1;
    size_t nl = e->n_lines;
    e->diff_order = ema_calloc(nr, sizeof(int));
    e->gff = ema_calloc(nl, sizeof(double));
    e->gxf = ema_calloc(nl * nr, sizeof(double complex));
    e->gxx = ema_calloc(nl * nr, sizeof(double));
    if (!e->diff_order || !e->gff || !e->gxf || !e->gxx) {
        ema_frf_estimator_destroy(e);
        return ema_fail(err, EMA_ENOMEM, "estimator: out of memory");
    }
    if (sums_only) {
        e->cfg.diff_order = NULL;
        *out = e;
        return EMA_OK;
    }
    e->wf = ema_calloc(n, sizeof(double));
    e->we = ema_calloc(n, sizeof(double));
    e->tbuf = fftw_alloc_real(n);
    e->fbuf = fftw_alloc_complex(e->n_half);
    e->F = ema_calloc(nl, sizeof(double complex));
    e->X = ema_calloc(nl * nr, sizeof(double complex));
    if (!e->wf || !e->we || !e->tbuf || !e->fbuf || !e->F || !e->X) {
        ema_frf_estimator_destroy(e);
        return ema_fail(err, EMA_ENOMEM, "estimator: out of memory");
    }
    if (cfg->diff_order)
        memcpy(e->diff_order, cfg->diff_order, nr * sizeof(int));
    e->cfg.diff_order = e->diff_order;
    double dt = 1.0 / cfg->fs_hz;
    ema_window_exponential(e->we, n, dt, cfg->exp_tau_s);
    ema_window_force(e->wf, n, cfg->force_flat, cfg->force_taper);
    for (size_t k = 0; k < n; k++)
        e->wf[k] *= e->we[k];
    ema_fftw_lock();
    e->plan = fftw_plan_dft_r2c_1d((int)n, e->tbuf, e->fbuf, FFTW_ESTIMATE);
    ema_fftw_unlock();
    if (!e->plan) {
        ema_frf_estimator_destroy(e);
        return ema_fail(err, EMA_EINTERNAL, "estimator: FFTW could not make a plan");
    }
    *out = e;
    return EMA_OK;
}

ema_status ema_frf_estimator_create(ema_frf_estimator **out, const ema_frf_config *cfg,
                                    ema_error *err)
{
    return estimator_create(out, cfg, 0, err);
}

void ema_frf_estimator_reset(ema_frf_estimator *e)
{
    size_t nl = e->n_lines, nr = e->cfg.n_resp;
    memset(e->gff, 0, nl * sizeof *e->gff);
    memset(e->gxf, 0, nl * nr * sizeof *e->gxf);
    memset(e->gxx, 0, nl * nr * sizeof *e->gxx);
    e->count = 0;
}

size_t ema_frf_estimator_count(const ema_frf_estimator *e)
{
    return e->count;
}

void ema_frf_estimator_lines(const ema_frf_estimator *e, size_t *k0, size_t *n_lines)
{
    *k0 = e->k0;
    *n_lines = e->n_lines;
}

/* Spectrum of x windowed by w, kept lines only, scaled by dt (continuous Fourier transform). */
static void spectrum(ema_frf_estimator *e, const double *x, const double *w, double complex *out)
{
    size_t n = e->cfg.block_len;
    double dt = 1.0 / e->cfg.fs_hz;
    for (size_t k = 0; k < n; k++)
        e->tbuf[k] = x[k] * w[k];
    fftw_execute(e->plan);
    for (size_t k = 0; k < e->n_lines; k++)
        out[k] = e->fbuf[e->k0 + k] * dt;
}

ema_status ema_frf_estimator_push(ema_frf_estimator *e, const double *force,
                                  const double *const *resp, ema_hit *hit, ema_error *err)
{
    if (!force || !resp || !e->plan)
        return ema_fail(err, EMA_EINVAL, "estimator: no data");
    if (hit && hit->verdict != EMA_HIT_OK)
        return EMA_OK;
    size_t n = e->cfg.block_len, nl = e->n_lines, nr = e->cfg.n_resp;
    double df = e->cfg.fs_hz / (double)n;
    spectrum(e, force, e->wf, e->F);
    /* pulse spectrum: how far it falls inside the band, against its level at 0 Hz */
    if (e->cfg.pulse_drop_db > 0) {
        double f0 = 0;
        for (size_t k = 0; k < n; k++)
            f0 += force[k] * e->wf[k];
        f0 = fabs(f0) / e->cfg.fs_hz;
        double worst = INFINITY;
        size_t kw = 0;
        double lo = e->cfg.check_lo_hz, hi = e->cfg.check_hi_hz > 0 ? e->cfg.check_hi_hz : INFINITY;
        for (size_t k = 0; k < nl; k++) {
            double f = (double)(e->k0 + k) * df;
            if (f >= lo && f <= hi && cabs(e->F[k]) < worst)
                worst = cabs(e->F[k]), kw = k;
        }
        double drop_db = 20.0 * log10(f0 / fmax(worst, 1e-300));
        if (f0 > 0 && isfinite(worst) && drop_db > e->cfg.pulse_drop_db) {
            ema_hit_reject(hit, EMA_HIT_PULSE_TOO_LONG,
                        "pulse too long for the band: force spectrum %.1f dB down at %.1f Hz "
                        "(limit %.0f dB)",
                        drop_db, (double)(e->k0 + kw) * df, e->cfg.pulse_drop_db);
            return EMA_OK;
        }
    }
    size_t tail = n / 20 < 8 ? 8 : n / 20;
    for (size_t j = 0; j < nr; j++) {
        const double *x = resp[j];
        if (e->cfg.decay_limit > 0) {
            double peak = 0, s2 = 0;
            for (size_t k = 0; k < n; k++) {
                double v = fabs(x[k] * e->we[k]);
                if (v > peak)
                    peak = v;
            }
            for (size_t k = n - tail; k < n; k++)
                s2 += (x[k] * e->we[k]) * (x[k] * e->we[k]);
            double rms = sqrt(s2 / (double)tail);
            /* a tail at the level of the noise before the hit has decayed: this keeps channels
             * that see only sensor noise (a fixed rim) */
            double noise = 0;
            size_t np = e->cfg.noise_frames < n ? e->cfg.noise_frames : 0;
            for (size_t k = 0; k < np; k++)
                noise += x[k] * x[k];
            noise = np >= 8 ? sqrt(noise / (double)np) : 0.0;
            if (peak > 0 && rms > e->cfg.decay_limit * peak && rms > 3.0 * noise) {
                ema_hit_reject(hit, EMA_HIT_NOT_DECAYED,
                            "response %zu not decayed by the block end: last 5 %% at %.1f %% of "
                            "its peak (limit %.1f %%)",
                            j + 1, 100.0 * rms / peak, 100.0 * e->cfg.decay_limit);
                return EMA_OK;
            }
        }
        spectrum(e, x, e->we, e->X + j * nl);
        int p = e->diff_order[j];
        if (p != 0)
            for (size_t k = 0; k < nl; k++) {
                double complex iw = I * 2.0 * M_PI * (double)(e->k0 + k) * df;
                double complex f = 1.0;
                for (int q = 0; q < abs(p); q++)
                    f *= iw;
                e->X[j * nl + k] = p > 0 ? e->X[j * nl + k] * f
                                   : cabs(f) > 0 ? e->X[j * nl + k] / f : 0.0;
            }
    }
    for (size_t k = 0; k < nl; k++) {
        double complex F = e->F[k];
        e->gff[k] += creal(F) * creal(F) + cimag(F) * cimag(F);
        for (size_t j = 0; j < nr; j++) {
            double complex X = e->X[j * nl + k];
            e->gxf[j * nl + k] += X * conj(F);
            e->gxx[j * nl + k] += creal(X) * creal(X) + cimag(X) * cimag(X);
        }
    }
    e->count++;
    return EMA_OK;
}

ema_status ema_frf_estimator_merge(ema_frf_estimator *dst, const ema_frf_estimator *src,
                                   ema_error *err)
{
    if (dst->n_lines != src->n_lines || dst->k0 != src->k0 || dst->cfg.n_resp != src->cfg.n_resp)
        return ema_fail(err, EMA_EDIM, "estimator merge: different line sets");
    size_t nl = dst->n_lines, nr = dst->cfg.n_resp;
    for (size_t k = 0; k < nl; k++)
        dst->gff[k] += src->gff[k];
    for (size_t k = 0; k < nl * nr; k++) {
        dst->gxf[k] += src->gxf[k];
        dst->gxx[k] += src->gxx[k];
    }
    dst->count += src->count;
    return EMA_OK;
}

ema_status ema_frf_estimator_result(const ema_frf_estimator *e, ema_estimator which,
                                    double complex *h, double *coh, size_t ld, ema_error *err)
{
    if (e->count == 0)
        return ema_fail(err, EMA_ENODATA, "no accepted hit");
    size_t nl = e->n_lines, nr = e->cfg.n_resp;
    for (size_t j = 0; j < nr; j++)
        for (size_t k = 0; k < nl; k++) {
            double gff = e->gff[k], gxx = e->gxx[j * nl + k];
            double complex gxf = e->gxf[j * nl + k];
            double a2 = creal(gxf) * creal(gxf) + cimag(gxf) * cimag(gxf);
            double complex v = 0;
            if (gff > 0 && a2 > 0) {
                switch (which) {
                case EMA_H1: v = gxf / gff; break;
                case EMA_H2: v = gxx / conj(gxf); break;
                case EMA_HV: {
                    double d = gxx - gff;
                    v = (d + sqrt(d * d + 4.0 * a2)) / (2.0 * conj(gxf));
                    break;
                }
                }
            }
            h[k + j * ld] = v;
            if (coh) {
                double c = gff > 0 && gxx > 0 ? a2 / (gff * gxx) : 0.0;
                coh[k + j * ld] = c > 1.0 ? 1.0 : c;
            }
        }
    return EMA_OK;
}

/* ---- campaign run ---------------------------------------------------------------------- */

void ema_frf_report_free(ema_frf_report *r)
{
    if (!r)
        return;
    free(r->recordings);
    free(r);
}

void ema_frf_run_options_default(ema_frf_run_options *o)
{
    memset(o, 0, sizeof *o);
    o->estimator = -1;
}

typedef struct {
    const ema_campaign *c;
    const ema_frf_run_options *opt;
    ema_frf_config cfg;          /* settled by the first recording */
    size_t n_resp;
    size_t *resp_ch;             /* campaign channel index of each response */
    double *resp_factor;         /* raw sample -> SI */
    int *diff_order;
    double force_factor;
    int max_channel;
    size_t n_groups;
    int *group_node;             /* excitation node of each group */
    size_t *rec_group;           /* group of each recording */
    ema_frf_estimator **group;   /* running sums per group */
    ema_frf_report *report;
    pthread_mutex_t lock;
    atomic_size_t next;
    atomic_size_t done;
    atomic_size_t n_samples;
    atomic_int failed;
    ema_error err;               /* first failure */
    size_t fail_rec;
} run_ctx;

static int diff_order_of(ema_quantity q, ema_frf_type t)
{
    int qo = q == EMA_QTY_ACCELERATION ? 2 : q == EMA_QTY_VELOCITY ? 1 : 0;
    int to = t == EMA_FRF_ACCELERANCE ? 2 : t == EMA_FRF_MOBILITY ? 1 : 0;
    return to - qo;
}

static void record_failure(run_ctx *x, size_t rec, const ema_error *e)
{
    pthread_mutex_lock(&x->lock);
    if (!x->failed || rec < x->fail_rec) {
        x->err = *e;
        x->fail_rec = rec;
    }
    x->failed = 1;
    pthread_mutex_unlock(&x->lock);
}

/* Read a recording and check it against the campaign. */
static ema_status load_recording(run_ctx *x, size_t i, ema_recording **out, ema_error *err)
{
    const ema_recording_spec *rs = &x->c->recordings[i];
    ema_status st = ema_recording_read(rs->file, 0, out, err);
    if (st)
        return st;
    ema_recording *r = *out;
    if (r->n_channels != x->max_channel) {
        ema_fail(err, EMA_EFORMAT, "%s: %d channels, the campaign describes %d", rs->file,
                 r->n_channels, x->max_channel);
        goto bad;
    }
    if (x->cfg.fs_hz > 0 && r->fs_hz != x->cfg.fs_hz) {
        ema_fail(err, EMA_EFORMAT, "%s: sample rate %g Hz, expected %g Hz like %s", rs->file,
                 r->fs_hz, x->cfg.fs_hz, x->c->recordings[0].file);
        goto bad;
    }
    x->n_samples += r->n_frames * (size_t)r->n_channels;
    return EMA_OK;
bad:
    ema_recording_free(r);
    *out = NULL;
    return err ? err->status : EMA_EFORMAT;
}

/* Process one recording with a worker's estimator; merge into its group. */
static ema_status process_recording(run_ctx *x, size_t i, ema_recording *r,
                                    ema_frf_estimator *est, double *scratch, ema_error *err)
{
    const ema_campaign *c = x->c;
    const ema_recording_spec *rs = &c->recordings[i];
    ema_frf_recording_report *rep = &x->report->recordings[i];
    size_t n = r->n_frames, nr = x->n_resp, bl = x->cfg.block_len;
    const double *raw_force = r->data + (size_t)(c->channels[c->force_index].channel - 1) * n;
    /* force in newtons for detection */
    double *force = scratch;
    for (size_t k = 0; k < n; k++)
        force[k] = raw_force[k] * x->force_factor;
    ema_hit hits[64];
    size_t n_found = 0;
    ema_status st = ema_hits_find(force, n, r->fs_hz, &c->processing, hits, 64, &n_found, err);
    if (st) {
        ema_error_prefix(err, "%s", rs->file);
        return st;
    }
    size_t nh = n_found < 64 ? n_found : 64;
    rep->n_found = n_found;
    const double *chans[1024];
    for (int ch = 0; ch < r->n_channels; ch++)
        chans[ch] = r->data + (size_t)ch * n;
    size_t force_ch = (size_t)(c->channels[c->force_index].channel - 1);
    ema_frf_estimator_reset(est);
    double *fblock = scratch + n;
    double *rblock = fblock + bl;
    const double *rptr[4096];
    for (size_t h = 0; h < nh; h++) {
        ema_hit *hit = &hits[h];
        ema_hit_check_block(hit, bl, chans, (size_t)r->n_channels, force_ch, n, r->bits, r->fs_hz,
                            &c->processing);
        if (h + 1 < nh && hit->block_start + bl - hit->lead_zeros > hits[h + 1].block_start)
            ema_hit_reject(hit, EMA_HIT_NO_ROOM, "block of %.3f s runs into the next hit at %.3f s",
                           (double)bl / r->fs_hz, (double)hits[h + 1].trigger / r->fs_hz);
        if (hit->verdict != EMA_HIT_OK)
            continue;
        size_t b0 = hit->block_start, lz = hit->lead_zeros, span = bl - lz;
        /* remove the offsets seen before the pulse */
        size_t npre = hit->pulse_start > b0 ? hit->pulse_start - b0 : 0;
        double mean = 0;
        if (npre >= 8) {
            for (size_t k = 0; k < npre; k++)
                mean += force[b0 + k];
            mean /= (double)npre;
        }
        for (size_t k = 0; k < lz; k++)
            fblock[k] = 0.0;
        for (size_t k = 0; k < span; k++)
            fblock[lz + k] = force[b0 + k] - mean;
        for (size_t j = 0; j < nr; j++) {
            const double *xr = r->data + (size_t)(c->channels[x->resp_ch[j]].channel - 1) * n;
            double *dst = rblock + j * bl;
            double m = 0;
            if (npre >= 8) {
                for (size_t k = 0; k < npre; k++)
                    m += xr[b0 + k];
                m /= (double)npre;
            }
            for (size_t k = 0; k < lz; k++)
                dst[k] = 0.0;
            for (size_t k = 0; k < span; k++)
                dst[lz + k] = (xr[b0 + k] - m) * x->resp_factor[j];
            rptr[j] = dst;
        }
        if ((st = ema_frf_estimator_push(est, fblock, rptr, hit, err)))
            return st;
    }
    rep->n_hits = nh;
    memcpy(rep->hits, hits, nh * sizeof *hits);
    rep->n_accepted = ema_frf_estimator_count(est);
    rep->min_coherence = NAN;
    if (rep->n_accepted == 0) {
        char why[400] = "";
        for (size_t h = 0; h < nh && strlen(why) < 300; h++) {
            size_t l = strlen(why);
            snprintf(why + l, sizeof why - l, "%shit %zu at %.3f s: %s", h ? "; " : "", h + 1,
                     (double)hits[h].trigger / r->fs_hz, hits[h].reason);
        }
        return ema_fail(err, EMA_ENODATA, "%s: no accepted hit (%zu found: %s)", rs->file,
                        n_found, why);
    }
    pthread_mutex_lock(&x->lock);
    st = ema_frf_estimator_merge(x->group[x->rec_group[i]], est, err);
    pthread_mutex_unlock(&x->lock);
    return st;
}

static void *worker(void *arg)
{
    run_ctx *x = arg;
    ema_error err;
    ema_error_clear(&err);
    ema_frf_estimator *est = NULL;
    double *scratch = NULL;
    size_t scratch_cap = 0;
    if (ema_frf_estimator_create(&est, &x->cfg, &err)) {
        record_failure(x, 0, &err);
        return NULL;
    }
    for (;;) {
        size_t i = atomic_fetch_add(&x->next, 1);
        if (i >= x->c->n_recordings || x->failed)
            break;
        ema_recording *r = NULL;
        ema_status st = load_recording(x, i, &r, &err);
        if (!st) {
            size_t need = r->n_frames + x->cfg.block_len * (1 + x->n_resp);
            if (need > scratch_cap) {
                free(scratch);
                scratch = need <= SIZE_MAX / sizeof *scratch ? malloc(need * sizeof *scratch)
                                                             : NULL;
                scratch_cap = scratch ? need : 0;
            }
            st = scratch ? process_recording(x, i, r, est, scratch, &err)
                         : ema_fail(&err, EMA_ENOMEM, "out of memory");
        }
        ema_recording_free(r);
        if (st) {
            record_failure(x, i, &err);
            break;
        }
        size_t d = atomic_fetch_add(&x->done, 1) + 1;
        if (x->opt->progress)
            x->opt->progress(x->opt->progress_ctx, d, x->c->n_recordings);
    }
    free(scratch);
    ema_frf_estimator_destroy(est);
    return NULL;
}

static void free_ctx(run_ctx *x)
{
    if (x->group)
        for (size_t g = 0; g < x->n_groups; g++)
            ema_frf_estimator_destroy(x->group[g]);
    free(x->group);
    free(x->group_node);
    free(x->rec_group);
    free(x->resp_ch);
    free(x->resp_factor);
    free(x->diff_order);
    pthread_mutex_destroy(&x->lock);
}

ema_status ema_frf_run(const ema_campaign *c, const ema_frf_run_options *opt_in,
                       ema_frf_set **out, ema_frf_report **report_out, ema_error *err)
{
    *out = NULL;
    if (report_out)
        *report_out = NULL;
    ema_frf_run_options dflt;
    ema_frf_run_options_default(&dflt);
    const ema_frf_run_options *opt = opt_in ? opt_in : &dflt;
    run_ctx x;
    memset(&x, 0, sizeof x);
    pthread_mutex_init(&x.lock, NULL);
    x.c = c;
    x.opt = opt;
    ema_status st = EMA_OK;
    const ema_processing *p = &c->processing;
    ema_estimator which = opt->estimator >= 0 ? (ema_estimator)opt->estimator : p->estimator;

    x.n_resp = c->n_channels - 1;
    x.resp_ch = ema_calloc(x.n_resp, sizeof *x.resp_ch);
    x.resp_factor = ema_calloc(x.n_resp, sizeof *x.resp_factor);
    x.diff_order = ema_calloc(x.n_resp, sizeof *x.diff_order);
    x.rec_group = ema_calloc(c->n_recordings, sizeof *x.rec_group);
    x.group_node = ema_calloc(c->n_recordings, sizeof *x.group_node);
    ema_frf_report *rep = ema_calloc(1, sizeof *rep);
    if (rep)
        rep->recordings = ema_calloc(c->n_recordings, sizeof *rep->recordings);
    if (!x.resp_ch || !x.resp_factor || !x.diff_order || !x.rec_group || !x.group_node || !rep ||
        !rep->recordings) {
        ema_frf_report_free(rep);
        free_ctx(&x);
        return ema_fail(err, EMA_ENOMEM, "out of memory");
    }
    x.report = rep;
    rep->n_recordings = c->n_recordings;
    for (size_t i = 0, j = 0; i < c->n_channels; i++) {
        const ema_channel *ch = &c->channels[i];
        if (ch->channel > x.max_channel)
            x.max_channel = ch->channel;
        if (i == c->force_index) {
            x.force_factor = ch->scale * ch->unit_factor;
            continue;
        }
        x.resp_ch[j] = i;
        x.resp_factor[j] = ch->scale * ch->unit_factor;
        x.diff_order[j] = diff_order_of(ch->quantity, c->frf_type);
        j++;
    }
    for (size_t i = 0; i < c->n_recordings; i++) {
        int node = c->recordings[i].excitation_node;
        size_t g;
        for (g = 0; g < x.n_groups; g++)
            if (x.group_node[g] == node)
                break;
        if (g == x.n_groups)
            x.group_node[x.n_groups++] = node;
        x.rec_group[i] = g;
    }

    /* The first recording settles the sample rate and, unless given, the block length. */
    ema_recording *r0 = NULL;
    if ((st = load_recording(&x, 0, &r0, err)))
        goto done;
    double fs = r0->fs_hz;
    size_t bl;
    {
        double *force = ema_calloc(r0->n_frames, sizeof *force);
        if (!force) {
            st = ema_fail(err, EMA_ENOMEM, "out of memory");
            goto done;
        }
        const double *raw =
            r0->data + (size_t)(c->channels[c->force_index].channel - 1) * r0->n_frames;
        for (size_t k = 0; k < r0->n_frames; k++)
            force[k] = raw[k] * x.force_factor;
        ema_hit hits[64];
        size_t nf = 0;
        st = ema_hits_find(force, r0->n_frames, fs, p, hits, 64, &nf, err);
        free(force);
        if (st) {
            ema_error_prefix(err, "%s", c->recordings[0].file);
            goto done;
        }
        if (p->block_s > 0) {
            bl = (size_t)llround(p->block_s * fs);
        } else {
            bl = ema_hits_max_block(hits, nf < 64 ? nf : 64, r0->n_frames);
        }
        double fw = p->force_window_s;
        if (!(fw > 0)) {
            double width_s = (double)(hits[0].pulse_end - hits[0].pulse_start) / fs;
            fw = fmax(10.0 * width_s, 0.002);
        }
        size_t pre = hits[0].trigger - hits[0].block_start + hits[0].lead_zeros;
        size_t need = pre + (size_t)ceil(fw * fs) + 16;
        double pulse_s = (double)(hits[0].pulse_end - hits[0].pulse_start) / fs;
        if (p->force_window_s <= 0 && pulse_s * fs >= (double)bl) {
            st = ema_fail(err, EMA_EFORMAT,
                          "%s: force pulse at %.3f s lasts %.3f s, as long as the block: the "
                          "force channel is clipped or does not return to zero",
                          c->recordings[0].file, (double)hits[0].trigger / fs, pulse_s);
            goto done;
        }
        if (bl < 16 || bl < need) {
            st = ema_fail(err, EMA_EFORMAT,
                          "%s: too short for one block: %zu frames available after the first "
                          "hit, at least %zu needed",
                          c->recordings[0].file, bl, need < 16 ? 16 : need);
            goto done;
        }
        double hi = p->band_hi_hz > 0 ? p->band_hi_hz : fs / 2.56;
        if (hi > fs / 2.0 * (1 + 1e-12)) {
            st = ema_fail(err, EMA_EINVAL,
                          "%s: processing.band_hz: high edge %g Hz is above the Nyquist "
                          "frequency %g Hz",
                          c->path, hi, fs / 2.0);
            goto done;
        }
        ema_frf_config_default(&x.cfg, fs, bl, x.n_resp);
        x.cfg.band_lo_hz = opt->full_band ? 0.0 : p->band_lo_hz;
        x.cfg.band_hi_hz = opt->full_band ? fs / 2.0 : hi;
        /* force window: flat from the block start to fw after the trigger, taper over fw / 4 */
        x.cfg.force_flat = pre + (size_t)llround(fw * fs);
        x.cfg.force_taper = (size_t)llround(0.25 * fw * fs);
        if (x.cfg.force_taper < 2)
            x.cfg.force_taper = 2;
        x.cfg.exp_tau_s = ema_window_exp_tau((double)bl / fs, p->exp_window_end);
        x.cfg.diff_order = x.diff_order;
        x.cfg.decay_limit = p->decay_limit;
        x.cfg.noise_frames = pre > 16 ? pre - 16 : 0;
        x.cfg.pulse_drop_db = p->pulse_drop_db;
        /* the pulse check looks at the analysis band, also when every line is kept */
        x.cfg.check_lo_hz = p->band_lo_hz;
        x.cfg.check_hi_hz = hi;
        rep->fs_hz = fs;
        rep->block_s = (double)bl / fs;
        rep->df_hz = fs / (double)bl;
        rep->force_window_s = fw;
        rep->exp_tau_s = x.cfg.exp_tau_s;
    }
    x.group = ema_calloc(x.n_groups, sizeof *x.group);
    if (!x.group) {
        st = ema_fail(err, EMA_ENOMEM, "out of memory");
        goto done;
    }
    for (size_t g = 0; g < x.n_groups; g++)
        if ((st = estimator_create(&x.group[g], &x.cfg, 1, err)))
            goto done;
    {
        /* recording 0 on this thread, the rest on the workers */
        ema_frf_estimator *est = NULL;
        if ((st = ema_frf_estimator_create(&est, &x.cfg, err)))
            goto done;
        double *scratch = ema_calloc(r0->n_frames + bl * (1 + x.n_resp), sizeof *scratch);
        st = scratch ? process_recording(&x, 0, r0, est, scratch, err)
                     : ema_fail(err, EMA_ENOMEM, "out of memory");
        free(scratch);
        ema_frf_estimator_destroy(est);
        ema_recording_free(r0);
        r0 = NULL;
        if (st)
            goto done;
        x.done = 1;
        if (opt->progress)
            opt->progress(opt->progress_ctx, 1, c->n_recordings);
    }
    x.next = 1;
    if (c->n_recordings > 1) {
        long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
        int nt = opt->n_threads > 0 ? opt->n_threads : (int)(ncpu > 0 ? ncpu : 1);
        if ((size_t)nt > c->n_recordings - 1)
            nt = (int)(c->n_recordings - 1);
        if (nt > 64)
            nt = 64;
        pthread_t th[64];
        int started = 0;
        for (int t = 1; t < nt; t++)
            if (pthread_create(&th[started], NULL, worker, &x) == 0)
                started++;
        worker(&x);
        for (int t = 0; t < started; t++)
            pthread_join(th[t], NULL);
        if (x.failed) {
            if (err)
                *err = x.err;
            st = x.err.status ? x.err.status : EMA_EINTERNAL;
            goto done;
        }
    }
    rep->n_samples = x.n_samples;
    {
        size_t k0, nl;
        ema_frf_estimator_lines(x.group[0], &k0, &nl);
        ema_frf_set *set = NULL;
        if ((st = ema_frf_set_alloc(&set, nl, x.n_groups * x.n_resp, 1, err)))
            goto done;
        set->f0_hz = (double)k0 * fs / (double)bl;
        set->df_hz = fs / (double)bl;
        set->type = c->frf_type;
        set->exp_window_tau_s = x.cfg.exp_tau_s;
        for (size_t g = 0; g < x.n_groups; g++) {
            size_t base = g * x.n_resp;
            st = ema_frf_estimator_result(x.group[g], which, set->h + base * nl,
                                          set->coherence + base * nl, nl, err);
            if (st) {
                ema_frf_set_free(set);
                goto done;
            }
            const ema_point *ep = ema_campaign_point(c, x.group_node[g]);
            for (size_t j = 0; j < x.n_resp; j++) {
                const ema_channel *ch = &c->channels[x.resp_ch[j]];
                set->resp_node[base + j] = ch->node;
                set->resp_dir[base + j] = ch->direction;
                set->ref_node[base + j] = x.group_node[g];
                set->ref_dir[base + j] = ep ? ep->direction : EMA_DIR_RADIAL;
            }
        }
        /* smallest coherence in the band of the averaged FRFs each recording contributes to */
        for (size_t i = 0; i < c->n_recordings; i++) {
            size_t g = x.rec_group[i];
            int enough = ema_frf_estimator_count(x.group[g]) >= 2;
            double m = INFINITY;
            for (size_t j = 0; j < x.n_resp; j++) {
                double mj = INFINITY;
                for (size_t k = 0; k < nl; k++) {
                    double f = set->f0_hz + (double)k * set->df_hz;
                    if (f > 0 && f >= p->band_lo_hz && (p->band_hi_hz <= 0 || f <= p->band_hi_hz))
                        mj = fmin(mj, set->coherence[k + (g * x.n_resp + j) * nl]);
                }
                if (j < 16)
                    rep->recordings[i].min_coherence_resp[j] = enough && isfinite(mj) ? mj : NAN;
                m = fmin(m, mj);
            }
            rep->recordings[i].min_coherence = enough && isfinite(m) ? m : NAN;
        }
        if ((st = ema_frf_set_set_points(set, c->points, c->n_points, err))) {
            ema_frf_set_free(set);
            goto done;
        }
        *out = set;
    }
done:
    ema_recording_free(r0);
    free_ctx(&x);
    if (report_out)
        *report_out = rep;
    else
        ema_frf_report_free(rep);
    return st;
}
