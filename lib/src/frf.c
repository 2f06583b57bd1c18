/* Spectral estimation of FRFs from hammer hits (the campaign run is in frf_run.c). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ema/frf.h"
#include "ema/window.h"
#include "fftw_private.h"
#include "frf_private.h"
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

void ema_frf_from_sums(ema_estimator which, const double *gff, const double complex *gxf,
                       const double *gxx, size_t ld_sums, size_t first, size_t n_lines,
                       size_t n_resp, double complex *h, double *coh, size_t ld)
{
    for (size_t j = 0; j < n_resp; j++)
        for (size_t q = 0; q < n_lines; q++) {
            size_t k = first + q;
            double complex v;
            double c;
            ema_frf_value(which, gff[k], gxf[j * ld_sums + k], gxx[j * ld_sums + k], &v, &c);
            h[q + j * ld] = v;
            if (coh)
                coh[q + j * ld] = c;
        }
}

ema_status ema_frf_estimator_result(const ema_frf_estimator *e, ema_estimator which,
                                    double complex *h, double *coh, size_t ld, ema_error *err)
{
    if (e->count == 0)
        return ema_fail(err, EMA_ENODATA, "no accepted hit");
    ema_frf_from_sums(which, e->gff, e->gxf, e->gxx, e->n_lines, 0, e->n_lines, e->cfg.n_resp, h,
                      coh, ld);
    return EMA_OK;
}
