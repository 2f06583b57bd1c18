/* The campaign run of the FRF stage: settings from the first recording, the recordings shared
 * among worker threads, per hit one pass that removes offsets, scales, windows and measures the
 * decay, one FFT per channel, and the running sums per excitation node; the band from the data at
 * the end. */
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "ema/frf.h"
#include "ema/window.h"
#include "fftw_private.h"
#include "frf_private.h"
#include "internal.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#define MAX_HITS 64

/* What is summed per excitation node besides its cross and response spectra (which are summed
 * in the output set itself, see run_ctx.acc): the force spectrum and the hit count. */
typedef struct {
    double *gff;                 /* nl: sum of |F|^2 over the node's accepted hits */
    size_t count;                /* accepted hits */
    size_t n_rec;                /* recordings of the node */
    size_t merged;               /* of which added to the sums (or passed over: not accepted) */
    pthread_mutex_t lock;
    pthread_cond_t turn;         /* merged has changed, or the run has failed */
} node_sums;

typedef struct {
    const ema_campaign *c;
    const ema_frf_run_options *opt;
    const ema_processing *p;
    size_t nch;                  /* channels per frame in the files */
    size_t force_col;            /* 0-based column of the force */
    double force_factor;         /* raw force sample -> N */
    size_t nr;                   /* responses */
    size_t *resp_col;
    double *resp_factor;         /* raw sample -> SI */
    int *diff_order;
    /* settled by the first recording */
    double fs;
    size_t L, n_half;
    size_t pre;                  /* frames from the block start to the trigger */
    size_t fw_end;               /* the force window is 0 from this frame on */
    double tau;                  /* exponential window, s (0: none) */
    int block_auto;
    size_t nl;                   /* lines 0 .. nl - 1 kept while running */
    size_t nl_all;               /* the lines a band from the data may reach (to fs/2.56) */
    ema_hit hits0[MAX_HITS];     /* the first recording's hits, checked */
    size_t nh0;
    double *wf;                  /* L: force window times exponential window */
    double *we;                  /* L: exponential window, NULL when none */
    double complex **dfac;       /* per response: nl factors (i omega)^p, NULL when p = 0 */
    fftw_plan plan;              /* r2c of L points, shared by the workers (executing a plan on
                                    new arrays is thread-safe in FFTW) */
    int check_pulse;             /* the band was given: check each hit's force spectrum in it */
    size_t check_k0, check_k1;   /* lines of the pulse check */
    /* excitation nodes */
    size_t n_groups;
    int *group_node;
    size_t *rec_group;
    size_t *rec_pos;             /* a recording's place among its node's (in campaign order) */
    node_sums *node;             /* per excitation node */
    double *node_gff;            /* n_groups x nl: the nodes' gff arrays */
    ema_frf_set *acc;            /* nl lines x (node, response): h sums X conj(F), coherence sums
                                    |X|^2; turned into the FRFs and coherence of the band at the
                                    end, in place */
    ema_frf_report *report;
    pthread_mutex_t lock;
    atomic_size_t next;
    atomic_size_t done;
    atomic_size_t n_samples;
    atomic_int failed;
    ema_error err;               /* first failure that stops the run */
    size_t fail_rec;
    ema_error nodata;            /* first recording without an accepted hit */
    size_t nodata_rec, n_nodata;
} run_ctx;

/* What a worker holds: the recording being processed, one block per channel. */
typedef struct {
    ema_recbuf rb;
    double **tb;                 /* 1 + nr blocks of L (force first), 64-byte aligned */
    fftw_complex *spec;          /* n_half */
    fftw_complex *F;             /* n_half: force spectrum of the current hit */
    size_t *filled;              /* per block: frames from the start that may be non-zero */
    void *arena;                 /* the blocks, spectra and sums below point into it */
    /* the sums of the recording being processed (small enough to stay in cache over its hits;
     * the first accepted hit sets them): nl lines, then nl x nr; the worker's own arrays, or the
     * node's in the output set when the recording is its node's only one (direct) */
    double *gff;
    double complex *gxf;
    double *gxx;
    double *own_gff;
    double complex *own_gxf;
    double *own_gxx;
    int direct;
    size_t count;
} worker_ws;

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
    /* nobody waits for a turn in a run that has failed (see node_turn) */
    if (x->node)
        for (size_t g = 0; g < x->n_groups; g++) {
            pthread_mutex_lock(&x->node[g].lock);
            pthread_cond_broadcast(&x->node[g].turn);
            pthread_mutex_unlock(&x->node[g].lock);
        }
}

static void record_nodata(run_ctx *x, size_t rec, const ema_error *e)
{
    pthread_mutex_lock(&x->lock);
    if (!x->n_nodata || rec < x->nodata_rec) {
        x->nodata = *e;
        x->nodata_rec = rec;
    }
    x->n_nodata++;
    pthread_mutex_unlock(&x->lock);
}

/* Read recording i into b and check it against the campaign. */
static ema_status load_recording(run_ctx *x, size_t i, ema_recbuf *b, ema_error *err)
{
    const ema_recording_spec *rs = &x->c->recordings[i];
    ema_status st = ema_recbuf_read(b, rs->file, 0, err);
    if (st)
        return st;
    if ((size_t)b->n_channels != x->nch)
        return ema_fail(err, EMA_EFORMAT, "%s: %d channels, the campaign describes %zu", rs->file,
                        b->n_channels, x->nch);
    if (x->fs > 0 && b->fs_hz != x->fs)
        return ema_fail(err, EMA_EFORMAT, "%s: sample rate %g Hz, expected %g Hz like %s", rs->file,
                        b->fs_hz, x->fs, x->c->recordings[0].file);
    x->n_samples += b->n_frames * (size_t)b->n_channels;
    return EMA_OK;
}

static void worker_free(worker_ws *w, size_t nr)
{
    (void)nr;
    free(w->tb);
    free(w->filled);
    free(w->arena);
    ema_recbuf_free(&w->rb);
    memset(w, 0, sizeof *w);
}

/* Bytes of a piece of a worker's arena: a multiple of 64, so that every piece keeps the
 * alignment of the arena (what FFTW's SIMD code wants of its arrays). */
static size_t piece_bytes(size_t n, size_t size)
{
    return n > (SIZE_MAX - 64) / size ? SIZE_MAX : (n * size + 63) & ~(size_t)63;
}

/* Blocks and spectra for the settled block length (the recording buffer may already hold data),
 * in one arena (ema_alloc_big: pages faulted in at once, not one by one as loops reach them). */
static ema_status worker_blocks(run_ctx *x, worker_ws *w, ema_error *err)
{
    size_t nr = x->nr, L = x->L, nh = x->n_half;
    size_t b_tb = piece_bytes(L, sizeof(double)), b_sp = piece_bytes(nh, sizeof(fftw_complex));
    size_t b_gff = piece_bytes(nh, sizeof *w->gff), b_gxf = piece_bytes(nh, sizeof *w->gxf);
    size_t b_gxx = piece_bytes(nh, sizeof *w->gxx);
    size_t total = 0;
    int ok = b_tb < SIZE_MAX / 4096 && b_sp < SIZE_MAX / 4096 && b_gxf < SIZE_MAX / 4096;
    if (ok)
        total = (nr + 1) * b_tb + 2 * b_sp + b_gff + nr * (b_gxf + b_gxx);
    w->tb = ema_calloc(nr + 1, sizeof *w->tb);
    w->filled = ema_calloc(nr + 1, sizeof *w->filled);
    w->arena = ok ? ema_alloc_big(total + 64) : NULL;
    if (!w->tb || !w->filled || !w->arena)
        return ema_fail(err, EMA_ENOMEM, "out of memory");
    char *p = (char *)(((uintptr_t)w->arena + 63) & ~(uintptr_t)63);
    for (size_t j = 0; j <= nr; j++, p += b_tb) {
        w->tb[j] = (double *)p;
        memset(p, 0, L * sizeof(double));
    }
    w->spec = (fftw_complex *)p;
    w->F = (fftw_complex *)(p + b_sp);
    p += 2 * b_sp;
    w->gff = w->own_gff = (double *)p;
    w->gxf = w->own_gxf = (double complex *)(p + b_gff);
    w->gxx = w->own_gxx = (double *)(p + b_gff + nr * b_gxf);
    return EMA_OK;
}

/* Mean of x[k * s], k < n (0 for n < 8: too few frames to tell an offset from noise). */
static double offset_of(const double *x, size_t s, size_t n)
{
    if (n < 8)
        return 0.0;
    double m = 0;
    for (size_t k = 0; k < n; k++)
        m += x[k * s];
    return m / (double)n;
}

/* RMS of x[k * s] - m, k < n (0 for n < 8). */
static double noise_of(const double *x, size_t s, size_t n, double m)
{
    if (n < 8)
        return 0.0;
    double q = 0;
    for (size_t k = 0; k < n; k++)
        q += (x[k * s] - m) * (x[k * s] - m);
    return sqrt(q / (double)n);
}

/* Frames of the decay check at the end of the recorded part of a block. */
static size_t tail_frames(size_t L)
{
    return L / 20 < 8 ? 8 : L / 20;
}

/* Where the recorded part of a block ends early (the rest is zeros). */
typedef enum { CUT_NONE = 0, CUT_END, CUT_NEXT } cut_kind;

/* The overload check of one channel (as ema_hit_check_span): full scale, or three or more samples
 * at exactly the largest magnitude above 256 LSB. The frame is looked up only for the message. */
static int overload(ema_hit *hit, const ema_extreme *e, const double *x, size_t st, size_t span,
                    size_t c, int bits, double fs)
{
    double full = bits > 0 ? 1.0 - 2.0 * ldexp(1.0, -(bits - 1)) : INFINITY;
    double lsb = bits > 0 ? ldexp(1.0, -(bits - 1)) : 0.0;
    if (!(e->xmax > 0))
        return 0;
    int reach = e->xmax >= full, clip = e->xmax >= 256.0 * lsb && e->ties >= 3;
    if (!reach && !clip)
        return 0;
    size_t at = 0;
    while (at < span && fabs(x[at * st]) != e->xmax)
        at++;
    if (reach)
        ema_hit_reject(hit, EMA_HIT_OVERLOAD, "overload: channel %zu reaches full scale at %.4f s",
                       c + 1, (double)(hit->block_start + at) / fs);
    else
        ema_hit_reject(hit, EMA_HIT_OVERLOAD,
                       "overload: channel %zu clipped (%zu samples at %.6g) from %.4f s", c + 1,
                       e->ties, x[at * st], (double)(hit->block_start + at) / fs);
    return 1;
}

/* The force block of a hit in w->tb[0]: offset before the pulse removed, in newtons, force and
 * exponential windows; only the frames the force window leaves non-zero are written. */
static void force_block(const run_ctx *x, worker_ws *w, const ema_hit *hit, const double *d,
                        size_t span)
{
    size_t nch = x->nch, b0 = hit->block_start, lz = hit->lead_zeros, end = lz + span;
    size_t npre = hit->pulse_start > b0 ? hit->pulse_start - b0 : 0;
    if (npre > span)
        npre = span;
    const double *f = d + b0 * nch + x->force_col;
    double m = offset_of(f, nch, npre), s = x->force_factor;
    double *t = w->tb[0];
    size_t stop = end < x->fw_end ? end : x->fw_end;
    memset(t, 0, lz * sizeof *t);
    for (size_t k = lz; k < stop; k++)
        t[k] = (f[(k - lz) * nch] - m) * s * x->wf[k];
    if (stop < w->filled[0])
        memset(t + stop, 0, (w->filled[0] - stop) * sizeof *t);
    w->filled[0] = stop;
}

/* What the caller found out about a hit's block before push_hit. */
typedef struct {
    size_t span;           /* recorded frames from hit->block_start (the rest of the block is 0) */
    cut_kind cut;          /* why the span is shorter than the block */
    double cut_s;          /* where: the end of the recording or the next trigger, s */
    int into_next;         /* a given block length runs into the next hit (rejected after the
                              double-hit and overload checks, as ema_hit_check_block orders them) */
    double next_s;         /* the next trigger, s */
    const double *rest;    /* per response: its RMS just before the pulse */
    const double *noise;   /* per response: the recording's quietest rest */
    int bits;              /* bits of integer samples, 0 for float */
    size_t group;          /* the excitation node's index */
} block_info;

/* A response's spectrum X into the recording's sums, lines k < nl (interleaved complex): X times
 * df[k] first when df is not NULL, then gxf[k] = X conj(F) and gxx[k] = |X|^2, set (first) or
 * added. Two lines per turn with SSE2 where available, the same operations in the same order as
 * the scalar loop, so the same sums to the bit. */
static void cross_sums(const double *restrict X, const double *restrict F,
                       const double *restrict df, double *restrict gxf, double *restrict gxx,
                       size_t nl, int first)
{
    size_t k = 0;
#if defined(__SSE2__)
    for (; k + 2 <= nl; k += 2) {
        __m128d x0 = _mm_loadu_pd(X + 2 * k), x1 = _mm_loadu_pd(X + 2 * k + 2);
        __m128d xr = _mm_unpacklo_pd(x0, x1), xi = _mm_unpackhi_pd(x0, x1);
        if (df) {
            __m128d d0 = _mm_loadu_pd(df + 2 * k), d1 = _mm_loadu_pd(df + 2 * k + 2);
            __m128d dr = _mm_unpacklo_pd(d0, d1), di = _mm_unpackhi_pd(d0, d1);
            __m128d yr = _mm_sub_pd(_mm_mul_pd(xr, dr), _mm_mul_pd(xi, di));
            __m128d yi = _mm_add_pd(_mm_mul_pd(xr, di), _mm_mul_pd(xi, dr));
            xr = yr;
            xi = yi;
        }
        __m128d f0 = _mm_loadu_pd(F + 2 * k), f1 = _mm_loadu_pd(F + 2 * k + 2);
        __m128d fr = _mm_unpacklo_pd(f0, f1), fi = _mm_unpackhi_pd(f0, f1);
        __m128d re = _mm_add_pd(_mm_mul_pd(xr, fr), _mm_mul_pd(xi, fi));
        __m128d im = _mm_sub_pd(_mm_mul_pd(xi, fr), _mm_mul_pd(xr, fi));
        __m128d xx = _mm_add_pd(_mm_mul_pd(xr, xr), _mm_mul_pd(xi, xi));
        __m128d g0 = _mm_unpacklo_pd(re, im), g1 = _mm_unpackhi_pd(re, im);
        if (!first) {
            g0 = _mm_add_pd(_mm_loadu_pd(gxf + 2 * k), g0);
            g1 = _mm_add_pd(_mm_loadu_pd(gxf + 2 * k + 2), g1);
            xx = _mm_add_pd(_mm_loadu_pd(gxx + k), xx);
        }
        _mm_storeu_pd(gxf + 2 * k, g0);
        _mm_storeu_pd(gxf + 2 * k + 2, g1);
        _mm_storeu_pd(gxx + k, xx);
    }
#endif
    for (; k < nl; k++) {
        double xr = X[2 * k], xi = X[2 * k + 1], fr = F[2 * k], fi = F[2 * k + 1];
        if (df) {
            double dr = df[2 * k], di = df[2 * k + 1], yr = xr * dr - xi * di;
            xi = xr * di + xi * dr;
            xr = yr;
        }
        double re = xr * fr + xi * fi, im = xi * fr - xr * fi, xx = xr * xr + xi * xi;
        if (first) {
            gxf[2 * k] = re;
            gxf[2 * k + 1] = im;
            gxx[k] = xx;
        } else {
            gxf[2 * k] += re;
            gxf[2 * k + 1] += im;
            gxx[k] += xx;
        }
    }
}

/* One hit: every channel's block made in one pass (offsets removed, scaled, windowed) that also
 * gathers what the checks need (largest raw magnitude and its ties, the peak, the tail); then the
 * checks in the order of ema_hit_check_block and the spectral checks; if accepted, one FFT per
 * channel and the node's sums. Returns 1 when accepted. */
static int push_hit(run_ctx *x, worker_ws *w, ema_hit *hit, const double *d, const block_info *bi)
{
    size_t L = x->L, nch = x->nch, nl = x->nl, nr = x->nr, span = bi->span;
    size_t b0 = hit->block_start, lz = hit->lead_zeros, end = lz + span;
    size_t npre = hit->pulse_start > b0 ? hit->pulse_start - b0 : 0;
    const ema_processing *p = x->p;
    if (npre > span)
        npre = span;
    ema_extreme ex[1024];
    double peak_resp[1024], tail_rms[1024];
    /* force: the frames the force window leaves non-zero, then magnitude and double hit */
    const double *f = d + b0 * nch + x->force_col;
    size_t dbl = 0; /* 1 + frame of the first sample past the pulse above the double-hit level */
    force_block(x, w, hit, d, span);
    {
        size_t pe = hit->pulse_end - b0 < span ? hit->pulse_end - b0 : span;
        double lim = p->double_hit_level * fabs(f[(hit->peak - b0) * nch]);
        ema_extreme e = {0, 0};
        /* the largest magnitude with its ties, up to the pulse's end and after it; a sample
         * past the pulse above the double-hit level is looked for only when there is one */
        ema_extreme_fold(&e, f, nch, pe);
        if (ema_extreme_fold(&e, f + pe * nch, nch, span - pe) > lim)
            for (size_t k = pe; k < span && !dbl; k++)
                if (fabs(f[k * nch]) > lim)
                    dbl = k + 1;
        ex[x->force_col] = e;
    }
    /* responses: block, raw extreme, windowed peak and tail */
    size_t tail = tail_frames(L), t0 = end > tail ? end - tail : 0;
    for (size_t j = 0; j < nr; j++) {
        const double *restrict r = d + b0 * nch + x->resp_col[j];
        const double *restrict we = x->we;
        double m = offset_of(r, nch, npre), s = x->resp_factor[j];
        double *restrict t = w->tb[1 + j];
        memset(t, 0, lz * sizeof *t);
        double peak = 0, s2 = 0;
        ema_extreme e = {0, 0};
        ema_extreme_fold_copy(&e, r, nch, span, m, s, we ? we + lz : NULL, t + lz, &peak);
        for (size_t k = t0; k < end; k++)
            s2 += t[k] * t[k];
        if (end < w->filled[1 + j])
            memset(t + end, 0, (w->filled[1 + j] - end) * sizeof *t);
        w->filled[1 + j] = end;
        ex[x->resp_col[j]] = e;
        peak_resp[j] = peak;
        tail_rms[j] = sqrt(s2 / (double)(end - t0));
    }
    /* the checks of ema_hit_check_block, in its order */
    if (dbl) {
        size_t k = dbl - 1;
        ema_hit_reject(hit, EMA_HIT_DOUBLE,
                       "double hit: second pulse %.1f ms after the first, %.0f %% of its peak",
                       1e3 * (double)(k + b0 - hit->peak) / x->fs,
                       100.0 * fabs(f[k * nch]) / fabs(f[(hit->peak - b0) * nch]));
        return 0;
    }
    for (size_t c = 0; c < nch; c++) {
        const double *xc = d + b0 * nch + c;
        int used = c == x->force_col;
        for (size_t j = 0; j < nr && !used; j++)
            used = x->resp_col[j] == c;
        if (!used) {
            /* a channel the campaign does not use is checked all the same */
            ex[c] = (ema_extreme){0, 0};
            ema_extreme_fold(&ex[c], xc, nch, span);
        }
        if (overload(hit, &ex[c], xc, nch, span, c, bi->bits, x->fs))
            return 0;
    }
    if (bi->into_next) {
        ema_hit_reject(hit, EMA_HIT_NO_ROOM, "block of %.3f s runs into the next hit at %.3f s",
                       (double)L / x->fs, bi->next_s);
        return 0;
    }
    fftw_execute_dft_r2c(x->plan, w->tb[0], w->F);
    if (x->check_pulse) {
        /* how far the force spectrum falls inside the band, against its level at 0 Hz */
        double f0 = fabs(creal(w->F[0])), worst = INFINITY;
        size_t kw = 0;
        for (size_t k = x->check_k0; k <= x->check_k1 && k < nl; k++)
            if (cabs(w->F[k]) < worst)
                worst = cabs(w->F[k]), kw = k;
        double drop_db = 20.0 * log10(f0 / fmax(worst, 1e-300));
        if (f0 > 0 && isfinite(worst) && drop_db > p->pulse_drop_db) {
            ema_hit_reject(hit, EMA_HIT_PULSE_TOO_LONG,
                           "pulse too long for the band: force spectrum %.1f dB down at %.1f Hz "
                           "(limit %.0f dB)",
                           drop_db, (double)kw * x->fs / (double)L, p->pulse_drop_db);
            return 0;
        }
    }
    for (size_t j = 0; j < nr; j++) {
        double peak = peak_resp[j], rms = tail_rms[j], lim = p->decay_limit;
        /* still moving when the hit comes (the previous hit has not died out): more than the
         * decay limit of the peak and more than three times the quietest rest of the recording */
        if (lim > 0 && peak > 0 && bi->rest[j] > lim * peak && bi->rest[j] > 3.0 * bi->noise[j]) {
            ema_hit_reject(hit, EMA_HIT_NOT_AT_REST,
                           "response %zu still moving when the hit comes: %.1f %% of its peak "
                           "(limit %.1f %%)",
                           j + 1, 100.0 * bi->rest[j] / peak, 100.0 * lim);
            return 0;
        }
        /* a tail at the level of the recording's noise has decayed: this keeps channels that see
         * only sensor noise (a fixed rim) */
        if (lim > 0 && peak > 0 && rms > lim * peak && rms > 3.0 * bi->noise[j]) {
            if (bi->cut == CUT_END)
                ema_hit_reject(hit, EMA_HIT_NO_ROOM,
                               "block of %.3f s from %.3f s runs past the end of the recording "
                               "(%.3f s) before response %zu has decayed (%.1f %% of its peak)",
                               (double)L / x->fs, (double)b0 / x->fs, bi->cut_s, j + 1,
                               100.0 * rms / peak);
            else if (bi->cut == CUT_NEXT)
                ema_hit_reject(hit, EMA_HIT_NO_ROOM,
                               "block of %.3f s runs into the next hit at %.3f s before response "
                               "%zu has decayed (%.1f %% of its peak)",
                               (double)L / x->fs, bi->cut_s, j + 1, 100.0 * rms / peak);
            else
                ema_hit_reject(hit, EMA_HIT_NOT_DECAYED,
                               "response %zu not decayed by the block end: last 5 %% at %.1f %% of "
                               "its peak (limit %.1f %%)",
                               j + 1, 100.0 * rms / peak, 100.0 * lim);
            return 0;
        }
    }
    /* accepted: spectra and the recording's sums in real arithmetic (the common factor dt of
     * every spectrum cancels in every estimator and in the coherence, so it is left out); the
     * first accepted hit of the recording sets them */
    int first = w->count == 0;
    const double *restrict F = (const double *)w->F;
    double *restrict gff = w->gff;
    if (first)
        for (size_t k = 0; k < nl; k++)
            gff[k] = F[2 * k] * F[2 * k] + F[2 * k + 1] * F[2 * k + 1];
    else
        for (size_t k = 0; k < nl; k++)
            gff[k] += F[2 * k] * F[2 * k] + F[2 * k + 1] * F[2 * k + 1];
    for (size_t j = 0; j < nr; j++) {
        fftw_execute_dft_r2c(x->plan, w->tb[1 + j], w->spec);
        cross_sums((const double *)w->spec, F, (const double *)x->dfac[j],
                   (double *)(w->gxf + j * nl), w->gxx + j * nl, nl, first);
    }
    w->count++;
    return 1;
}

/* How much each response moves before each hit: the RMS (offset removed, SI units) over up to
 * tail_frames(L) recorded frames before the pulse, not reaching back before the previous pulse's
 * end; rest[h * nr + j]. noise[j]: the smallest of them over the hits, the recording's noise
 * (0 when no hit has 8 frames before it). */
static void rest_levels(const run_ctx *x, const double *d, const ema_hit *hits, size_t nh,
                        double *rest, double *noise)
{
    size_t nch = x->nch, nr = x->nr, win = tail_frames(x->L);
    for (size_t j = 0; j < nr; j++)
        noise[j] = INFINITY;
    for (size_t h = 0; h < nh; h++) {
        size_t stop = hits[h].pulse_start;
        size_t from = h > 0 ? hits[h - 1].pulse_end : 0;
        if (stop > win && stop - win > from)
            from = stop - win;
        size_t len = stop > from ? stop - from : 0;
        for (size_t j = 0; j < nr; j++) {
            const double *r = d + from * nch + x->resp_col[j];
            double m = offset_of(r, nch, len);
            double v = noise_of(r, nch, len, m) * fabs(x->resp_factor[j]);
            rest[h * nr + j] = v;
            if (len >= 8)
                noise[j] = fmin(noise[j], v);
        }
    }
    for (size_t j = 0; j < nr; j++)
        if (!isfinite(noise[j]))
            noise[j] = 0;
}

/* Recorded frames of hit h's block: L - lead zeros, or less when the block would run past the end
 * of the recording or into the next hit's block. Such a block is refused when the block length
 * was given; a block length chosen from the data completes it with zeros (the decay check then
 * looks at the end of what was recorded). Returns 0 when refused. cut (may be NULL) tells why the
 * span is short, cut_s (may be NULL) where. */
static size_t block_span(const run_ctx *x, ema_hit *hits, size_t h, size_t nh, size_t n,
                         cut_kind *cut, double *cut_s)
{
    ema_hit *hit = &hits[h];
    size_t L = x->L, b0 = hit->block_start, lz = hit->lead_zeros;
    size_t span = L > lz ? L - lz : 0;
    cut_kind k = CUT_NONE;
    double at = 0;
    hit->block_len = L;
    if (b0 + span > n) {
        if (!x->block_auto) {
            ema_hit_reject(hit, EMA_HIT_NO_ROOM,
                           "block of %.3f s from %.3f s runs past the end of the recording "
                           "(%.3f s)",
                           (double)L / x->fs, (double)b0 / x->fs, (double)n / x->fs);
            return 0;
        }
        span = n - b0;
        k = CUT_END;
        at = (double)n / x->fs;
    }
    if (x->block_auto && h + 1 < nh && b0 + span > hits[h + 1].block_start) {
        span = hits[h + 1].block_start - b0;
        k = CUT_NEXT;
        at = (double)hits[h + 1].trigger / x->fs;
    }
    if (cut)
        *cut = k;
    if (cut_s)
        *cut_s = at;
    return span;
}

/* Recording i's sums (w; ok = 0: it has none) into its node's, in the output set's arrays, in
 * campaign order whatever the order in which the workers finish (so that the sums, added in one
 * order, are the same to the bit for any number of threads): a recording waits for the turn of
 * its place among its node's recordings, unless the run has failed. The node's first recording
 * with sums is copied (the arrays are not read before); a node's only recording has summed in
 * place (direct). Under the node's lock. */
static void node_turn(run_ctx *x, const worker_ws *w, size_t i, int ok)
{
    size_t nl = x->nl, nr = x->nr, g = x->rec_group[i];
    node_sums *ns = &x->node[g];
    pthread_mutex_lock(&ns->lock);
    while (ns->merged != x->rec_pos[i] && !x->failed)
        pthread_cond_wait(&ns->turn, &ns->lock);
    if (ok && !w->direct) {
        int first = ns->count == 0;
        if (first)
            memcpy(ns->gff, w->gff, nl * sizeof *ns->gff);
        else
            for (size_t k = 0; k < nl; k++)
                ns->gff[k] += w->gff[k];
        for (size_t j = 0; j < nr; j++) {
            size_t col = g * nr + j;
            double complex *h = x->acc->h + col * nl;
            double *c = x->acc->coherence + col * nl;
            const double complex *a = w->gxf + j * nl;
            const double *b = w->gxx + j * nl;
            if (first) {
                memcpy(h, a, nl * sizeof *h);
                memcpy(c, b, nl * sizeof *c);
            } else {
                for (size_t k = 0; k < nl; k++)
                    h[k] += a[k], c[k] += b[k];
            }
        }
    }
    if (ok)
        ns->count += w->count;
    ns->merged++;
    pthread_cond_broadcast(&ns->turn);
    pthread_mutex_unlock(&ns->lock);
}

/* Find and check the hits of the recording in w->rb, estimate, add to its node's sums. */
static ema_status process_recording(run_ctx *x, worker_ws *w, size_t i, ema_error *err)
{
    const ema_campaign *c = x->c;
    const ema_recording_spec *rs = &c->recordings[i];
    ema_frf_recording_report *rep = &x->report->recordings[i];
    const ema_recbuf *rb = &w->rb;
    size_t n = rb->n_frames, nch = x->nch;
    const double *d = rb->data;
    ema_hit hits[MAX_HITS];
    size_t n_found = 0;
    rep->read = 1;
    ema_status st = ema_hits_find_strided(d + x->force_col, nch, x->force_factor, n, x->fs, x->p,
                                          hits, MAX_HITS, &n_found, err);
    if (st) {
        ema_error_prefix(err, "%s", rs->file);
        return st;
    }
    size_t nh = n_found < MAX_HITS ? n_found : MAX_HITS;
    rep->n_found = n_found;
    size_t accepted = 0;
    w->count = 0;
    /* a node's only recording sums into the node's arrays directly */
    size_t g = x->rec_group[i];
    w->direct = x->node[g].n_rec == 1;
    if (w->direct) {
        w->gff = x->node[g].gff;
        w->gxf = x->acc->h + g * x->nr * x->nl;
        w->gxx = x->acc->coherence + g * x->nr * x->nl;
    } else {
        w->gff = w->own_gff;
        w->gxf = w->own_gxf;
        w->gxx = w->own_gxx;
    }
    double rest[MAX_HITS * 64], *restp = rest, noise[64], *noisep = noise;
    if (x->nr > 64) {
        restp = ema_calloc(MAX_HITS * x->nr, sizeof *restp);
        noisep = ema_calloc(x->nr, sizeof *noisep);
        if (!restp || !noisep) {
            free(restp == rest ? NULL : restp);
            free(noisep == noise ? NULL : noisep);
            return ema_fail(err, EMA_ENOMEM, "out of memory");
        }
    }
    rest_levels(x, d, hits, nh, restp, noisep);
    for (size_t h = 0; h < nh; h++) {
        ema_hit *hit = &hits[h];
        cut_kind cut;
        double cut_s;
        size_t span = block_span(x, hits, h, nh, n, &cut, &cut_s);
        if (hit->verdict != EMA_HIT_OK)
            continue;
        block_info bi = {span, cut, cut_s, 0, 0.0, restp + h * x->nr, noisep, rb->bits,
                         x->rec_group[i]};
        if (!x->block_auto && h + 1 < nh && hit->block_start + span > hits[h + 1].block_start) {
            bi.into_next = 1;
            bi.next_s = (double)hits[h + 1].trigger / x->fs;
        }
        accepted += (size_t)push_hit(x, w, hit, d, &bi);
    }
    if (restp != rest) {
        free(restp);
        free(noisep);
    }
    rep->n_hits = nh;
    memcpy(rep->hits, hits, nh * sizeof *hits);
    rep->n_accepted = accepted;
    if (rep->n_accepted == 0) {
        char why[400] = "";
        for (size_t h = 0; h < nh && strlen(why) < 300; h++) {
            size_t l = strlen(why);
            snprintf(why + l, sizeof why - l, "%shit %zu at %.3f s: %s", h ? "; " : "", h + 1,
                     (double)hits[h].trigger / x->fs, hits[h].reason);
        }
        return ema_fail(err, EMA_ENODATA, "%s: no accepted hit (%zu found: %s)", rs->file,
                        n_found, why);
    }
    return EMA_OK;
}

/* After processing recording i (status st, detail in err): its sums into its node's, and note
 * it; 1 when the run must stop. */
static int finish_recording(run_ctx *x, const worker_ws *w, size_t i, ema_status st,
                            const ema_error *err)
{
    if (st && st != EMA_ENODATA)
        record_failure(x, i, err);
    node_turn(x, w, i, st == EMA_OK);
    if (st == EMA_ENODATA)
        record_nodata(x, i, err);
    else if (st)
        return 1;
    size_t d = atomic_fetch_add(&x->done, 1) + 1;
    if (x->opt->progress)
        x->opt->progress(x->opt->progress_ctx, d, x->c->n_recordings);
    return 0;
}

static void work_loop(run_ctx *x, worker_ws *w)
{
    ema_error err;
    ema_error_clear(&err);
    for (;;) {
        size_t i = atomic_fetch_add(&x->next, 1);
        if (i >= x->c->n_recordings || x->failed)
            break;
        ema_status st = load_recording(x, i, &w->rb, &err);
        if (!st)
            st = process_recording(x, w, i, &err);
        if (finish_recording(x, w, i, st, &err))
            break;
    }
}

static void *worker(void *arg)
{
    run_ctx *x = arg;
    worker_ws w;
    memset(&w, 0, sizeof w);
    ema_error err;
    ema_error_clear(&err);
    if (worker_blocks(x, &w, &err))
        record_failure(x, 0, &err);
    else
        work_loop(x, &w);
    worker_free(&w, x->nr);
    return NULL;
}

/* ---- settings from the data ------------------------------------------------------------------ */

static int opt_full(const run_ctx *x)
{
    return x->opt->full_band;
}

/* Tail RMS / peak of the block v[k] = (r[k st] - m) s, k < span (frames lz .. lz + span of the
 * block), under an exponential window ending at e (1: none), and the tail RMS itself. */
static double tail_ratio(const double *r, size_t st, double m, double sc, size_t span, size_t lz,
                         size_t L, double e, double *rms_out)
{
    size_t tail = tail_frames(L), end = lz + span, t0 = end > tail ? end - tail : 0;
    double step = e < 1.0 ? pow(e, 1.0 / (double)L) : 1.0, w = e < 1.0 ? pow(e, (double)lz / (double)L) : 1.0;
    double peak = 0, s2 = 0;
    for (size_t k = 0; k < span; k++, w *= step) {
        double a = fabs((r[k * st] - m) * sc * w);
        peak = fmax(peak, a);
        if (lz + k >= t0)
            s2 += a * a;
    }
    double rms = sqrt(s2 / (double)(end - t0));
    *rms_out = rms;
    return peak > 0 ? rms / peak : 0.0;
}

typedef struct {
    const double *r;    /* the response's first recorded frame in the recording (stride st) */
    size_t st;
    double m, sc;       /* its offset and factor to SI units: (r[k st] - m) sc */
    size_t span, lz;
    double noise;       /* RMS before the pulse */
    size_t resp;        /* 0-based response */
} decay_case;

/* Does every case pass the decay check under a window ending at e, with its limits scaled by
 * margin? Sets *worst (largest ratio among those that fail the noise exemption) and its response. */
static int all_decay(const decay_case *dc, size_t n, size_t L, double e, double limit,
                     double margin, double *worst, int *worst_resp)
{
    int ok = 1;
    *worst = 0;
    *worst_resp = 0;
    for (size_t q = 0; q < n; q++) {
        double rms, r = tail_ratio(dc[q].r, dc[q].st, dc[q].m, dc[q].sc, dc[q].span, dc[q].lz,
                                   L, e, &rms);
        double noise_e = 3.0 * dc[q].noise;
        if (rms <= margin * noise_e)
            continue;
        if (r > *worst)
            *worst = r, *worst_resp = (int)dc[q].resp + 1;
        if (r > margin * limit)
            ok = 0;
    }
    return ok;
}

/* The exponential window from the first recording's hits (rb, hits already checked):
 * 1 when every response decays in the block, else the largest end value (weakest window, at
 * least 0.01) that brings every tail to half the limit. */
static ema_status choose_exp_window(run_ctx *x, const ema_recbuf *rb, ema_hit *hits, size_t nh,
                                    double *end_value, ema_error *err)
{
    ema_frf_report *rep = x->report;
    size_t nch = x->nch, L = x->L, n = rb->n_frames;
    decay_case *dc = ema_calloc(nh * x->nr + 1, sizeof *dc);
    if (!dc)
        return ema_fail(err, EMA_ENOMEM, "out of memory");
    size_t nc = 0;
    ema_status st = EMA_OK;
    double *rest = ema_calloc(nh * x->nr + 1, sizeof *rest),
           *noise = ema_calloc(x->nr, sizeof *noise);
    if (!rest || !noise) {
        st = ema_fail(err, EMA_ENOMEM, "out of memory");
        goto done;
    }
    rest_levels(x, rb->data, hits, nh, rest, noise);
    for (size_t h = 0; h < nh; h++) {
        const ema_hit *hit = &hits[h];
        size_t span = block_span(x, hits, h, nh, n, NULL, NULL);
        if (hits[h].verdict != EMA_HIT_OK || span == 0)
            continue;
        size_t b0 = hit->block_start;
        size_t npre = hit->pulse_start > b0 ? hit->pulse_start - b0 : 0;
        if (npre > span)
            npre = span;
        size_t first = nc;
        int at_rest = 1;
        for (size_t j = 0; j < x->nr; j++) {
            const double *r = rb->data + b0 * nch + x->resp_col[j];
            double m = offset_of(r, nch, npre), s = x->resp_factor[j], peak = 0;
            decay_case *q = &dc[nc];
            q->r = r;
            q->st = nch;
            q->m = m;
            q->sc = s;
            for (size_t k = 0; k < span; k++) {
                double a = fabs((r[k * nch] - m) * s);
                peak = a > peak ? a : peak;
            }
            q->span = span;
            q->lz = hit->lead_zeros;
            q->noise = noise[j];
            q->resp = j;
            nc++;
            double rj = rest[h * x->nr + j];
            if (rj > x->p->decay_limit * peak && rj > 3.0 * noise[j])
                at_rest = 0;
        }
        if (!at_rest) {
            /* rejected whatever the window: not a measure of the decay */
            nc = first;
        }
    }
    double limit = x->p->decay_limit, worst;
    int wr;
    *end_value = 1.0;
    int ok = all_decay(dc, nc, L, 1.0, limit, 1.0, &worst, &wr);
    rep->tail_worst = worst;
    rep->tail_worst_resp = wr;
    if (ok || !(limit > 0))
        goto done;
    /* bisection on ln(e): the tail ratio falls monotonically as the window strengthens */
    double lo = log(0.01), hi = 0.0;
    if (!all_decay(dc, nc, L, 0.01, limit, 0.5, &worst, &wr)) {
        *end_value = 0.01;
        goto done;
    }
    for (int it = 0; it < 40; it++) {
        double mid = 0.5 * (lo + hi);
        if (all_decay(dc, nc, L, exp(mid), limit, 0.5, &worst, &wr))
            lo = mid;
        else
            hi = mid;
    }
    *end_value = exp(lo);
done:
    free(dc);
    free(rest);
    free(noise);
    return st;
}

/* Settle the block, windows and lines from the first recording (in w->rb). */
static ema_status settle(run_ctx *x, worker_ws *w, ema_error *err)
{
    const ema_campaign *c = x->c;
    const ema_processing *p = x->p;
    ema_frf_report *rep = x->report;
    const ema_recbuf *rb = &w->rb;
    double fs = rb->fs_hz;
    size_t n = rb->n_frames;
    ema_hit hits[MAX_HITS];
    size_t nf = 0;
    ema_status st = ema_hits_find_strided(rb->data + x->force_col, x->nch, x->force_factor, n, fs,
                                          p, hits, MAX_HITS, &nf, err);
    if (st) {
        ema_error_prefix(err, "%s", c->recordings[0].file);
        return st;
    }
    size_t nh = nf < MAX_HITS ? nf : MAX_HITS;
    x->fs = fs;
    size_t room = ema_hits_max_block(hits, nh, n);
    size_t L;
    if (p->block_s > 0) {
        L = (size_t)llround(p->block_s * fs);
    } else {
        L = ema_fft_smooth_below(room);
        x->block_auto = 1;
    }
    /* the force window: ten times the longest pulse (of the hits that are not double) */
    double width_s = 0;
    for (size_t h = 0; h < nh; h++)
        if (hits[h].verdict == EMA_HIT_OK || h == 0)
            width_s = fmax(width_s, (double)(hits[h].pulse_end - hits[h].pulse_start) / fs);
    double fw = p->force_window_s > 0 ? p->force_window_s : fmax(10.0 * width_s, 0.002);
    size_t pre = hits[0].trigger - hits[0].block_start + hits[0].lead_zeros;
    size_t need = pre + (size_t)ceil(fw * fs) + 16;
    double pulse_s = (double)(hits[0].pulse_end - hits[0].pulse_start) / fs;
    if (p->force_window_s <= 0 && pulse_s * fs >= (double)L)
        return ema_fail(err, EMA_EFORMAT,
                        "%s: force pulse at %.3f s lasts %.3f s, as long as the block: the force "
                        "channel is clipped or does not return to zero",
                        c->recordings[0].file, (double)hits[0].trigger / fs, pulse_s);
    if (L < 16 || L < need || L > ((size_t)1 << 30))
        return ema_fail(err, EMA_EFORMAT,
                        "%s: too short for one block: %zu frames available after the first hit, "
                        "at least %zu needed",
                        c->recordings[0].file, L, need < 16 ? 16 : need);
    int band_auto = !(p->band_hi_hz > 0);
    double hi = band_auto ? fs / 2.56 : p->band_hi_hz;
    if (hi > fs / 2.0 * (1 + 1e-12))
        return ema_fail(err, EMA_EINVAL,
                        "%s: processing.band_hz: high edge %g Hz is above the Nyquist frequency "
                        "%g Hz",
                        c->path, hi, fs / 2.0);
    double df = fs / (double)L;
    x->L = L;
    x->n_half = L / 2 + 1;
    size_t k_hi = (size_t)floor((opt_full(x) ? fs / 2.0 : hi) / df + 1e-9);
    if (k_hi > x->n_half - 1)
        k_hi = x->n_half - 1;
    size_t k_lo = (size_t)ceil(p->band_lo_hz / df - 1e-9);
    if (k_lo > k_hi)
        return ema_fail(err, EMA_EINVAL, "%s: processing.band_hz [%g, %g] Hz holds no line of "
                        "spacing %g Hz", c->path, p->band_lo_hz, hi, df);
    x->nl = x->nl_all = k_hi + 1;
    x->pre = pre;
    size_t flat = pre + (size_t)llround(fw * fs);
    size_t taper = (size_t)llround(0.25 * fw * fs);
    if (taper < 2)
        taper = 2;
    x->fw_end = flat + taper < L ? flat + taper : L;
    x->check_pulse = !band_auto && p->pulse_drop_db > 0;
    x->check_k0 = k_lo;
    x->check_k1 = (size_t)floor(hi / df + 1e-9);
    rep->fs_hz = fs;
    rep->block_len = L;
    rep->block_s = (double)L / fs;
    rep->df_hz = df;
    rep->block_from_data = x->block_auto;
    rep->block_room = room;
    rep->force_window_s = fw;
    rep->band_from_data = band_auto;
    rep->band_limit_hz = fs / 2.56;
    rep->band_lo_hz = p->band_lo_hz;
    rep->band_hi_hz = hi;
    rep->band_drop_hz = NAN;
    rep->band_edge_db = NAN;
    rep->pulse_drop_db = p->pulse_drop_db;
    /* the exponential window, given or from the decay of the first recording's responses */
    double e = p->exp_window_end;
    /* the first recording's hits with their blocks checked (the exponential window and the lines
     * kept while running are chosen from them) */
    {
        const double *chans[1024];
        for (size_t ch = 0; ch < x->nch; ch++)
            chans[ch] = rb->data + ch;
        memcpy(x->hits0, hits, nh * sizeof *hits);
        x->nh0 = nh;
        for (size_t h = 0; h < nh; h++) {
            size_t span = block_span(x, x->hits0, h, nh, n, NULL, NULL);
            if (x->hits0[h].verdict == EMA_HIT_OK)
                ema_hit_check_span(&x->hits0[h], span, chans, x->nch, x->nch, x->force_col,
                                   rb->bits, fs, p);
        }
    }
    if (!(e > 0)) {
        rep->exp_window_from_data = 1;
        ema_hit checked[MAX_HITS];
        memcpy(checked, x->hits0, nh * sizeof *hits);
        if ((st = choose_exp_window(x, rb, checked, nh, &e, err)))
            return st;
    } else {
        rep->tail_worst = NAN;
    }
    x->tau = ema_window_exp_tau((double)L / fs, e);
    rep->exp_window_end = x->tau > 0 ? e : 1.0;
    rep->exp_tau_s = x->tau;
    /* windows and the factors that turn responses into the FRF's quantity */
    x->wf = ema_calloc(L, sizeof *x->wf);
    x->dfac = ema_calloc(x->nr, sizeof *x->dfac);
    if (x->tau > 0)
        x->we = ema_calloc(L, sizeof *x->we);
    if (!x->wf || !x->dfac || (x->tau > 0 && !x->we))
        return ema_fail(err, EMA_ENOMEM, "out of memory");
    ema_window_force(x->wf, L, flat, taper);
    if (x->we) {
        ema_window_exponential(x->we, L, 1.0 / fs, x->tau);
        for (size_t k = 0; k < L; k++)
            x->wf[k] *= x->we[k];
    }
    for (size_t j = 0; j < x->nr; j++) {
        int po = x->diff_order[j];
        if (po == 0)
            continue;
        x->dfac[j] = ema_calloc(x->nl, sizeof *x->dfac[j]);
        if (!x->dfac[j])
            return ema_fail(err, EMA_ENOMEM, "out of memory");
        for (size_t k = 0; k < x->nl; k++) {
            double complex iw = I * 2.0 * M_PI * (double)k * df, f = 1.0;
            for (int q = 0; q < abs(po); q++)
                f *= iw;
            x->dfac[j][k] = po > 0 ? f : cabs(f) > 0 ? 1.0 / f : 0.0;
        }
    }
    return EMA_OK;
}

/* The lines kept while running, for a band from the data: the first recording's force spectrum
 * (its accepted-looking hits, normalised to 0 Hz, averaged) falls pulse_drop_db below its 0 Hz
 * level at line kc; the band of the whole campaign is taken to end below 1.5 kc (+ 8 lines).
 * If it does not, the run is made again with every line (see ema_frf_run), so the rule costs
 * nothing in exactness; it saves the sums of lines that no band reaches. */
static size_t provisional_lines(const run_ctx *x, worker_ws *w)
{
    size_t k_cap = x->nl_all - 1, n_half = x->n_half;
    double lim = pow(10.0, -x->p->pulse_drop_db / 10.0);
    double *mean = ema_calloc(k_cap + 1, sizeof *mean);
    if (!mean)
        return x->nl_all;
    int used = 0;
    for (size_t h = 0; h < x->nh0; h++) {
        const ema_hit *hit = &x->hits0[h];
        ema_hit tmp[MAX_HITS];
        memcpy(tmp, x->hits0, x->nh0 * sizeof *tmp);
        size_t span = block_span(x, tmp, h, x->nh0, w->rb.n_frames, NULL, NULL);
        if (hit->verdict != EMA_HIT_OK || tmp[h].verdict != EMA_HIT_OK || span == 0)
            continue;
        force_block(x, w, hit, w->rb.data, span);
        fftw_execute_dft_r2c(x->plan, w->tb[0], w->F);
        const double *F = (const double *)w->F;
        double g0 = F[0] * F[0] + F[1] * F[1];
        if (!(g0 > 0))
            continue;
        for (size_t k = 0; k <= k_cap && k < n_half; k++)
            mean[k] += (F[2 * k] * F[2 * k] + F[2 * k + 1] * F[2 * k + 1]) / g0;
        used++;
    }
    size_t keep = x->nl_all;
    for (size_t k = 1; used && k <= k_cap; k++)
        if (mean[k] / used < lim) {
            size_t want = k + k / 2 + 8;
            keep = want < x->nl_all ? want : x->nl_all;
            break;
        }
    free(mean);
    return keep;
}

/* The sums of every excitation node, for x->nl lines (the first recording of a node sets them). */
static ema_status alloc_sums(run_ctx *x, ema_error *err)
{
    ema_status st = ema_frf_set_alloc(&x->acc, x->nl, x->n_groups * x->nr, 0, err);
    if (st)
        return st;
    /* the arrays of the output set, written by the first recording of each node before they are
     * read (node_turn), in huge pages where the system has them */
    size_t n = x->nl * x->n_groups * x->nr;
    if (n > SIZE_MAX / sizeof *x->acc->h)
        return ema_fail(err, EMA_ENOMEM, "out of memory");
    free(x->acc->h);
    x->acc->h = ema_alloc_big(n * sizeof *x->acc->h);
    x->acc->coherence = ema_alloc_big(n * sizeof *x->acc->coherence);
    if (!x->acc->h || !x->acc->coherence)
        return ema_fail(err, EMA_ENOMEM, "out of memory");
    x->node = ema_calloc(x->n_groups, sizeof *x->node);
    if (!x->node)
        return ema_fail(err, EMA_ENOMEM, "out of memory");
    /* every node's force sums in one block (each written by the node's first recording) */
    if (x->nl > SIZE_MAX / sizeof(double) / x->n_groups)
        return ema_fail(err, EMA_ENOMEM, "out of memory");
    x->node_gff = ema_alloc_big(x->n_groups * x->nl * sizeof(double));
    if (!x->node_gff)
        return ema_fail(err, EMA_ENOMEM, "out of memory");
    memset(x->node_gff, 0, x->n_groups * x->nl * sizeof(double));
    for (size_t i = 0; i < x->c->n_recordings; i++)
        x->rec_pos[i] = x->node[x->rec_group[i]].n_rec++;
    for (size_t g = 0; g < x->n_groups; g++) {
        pthread_mutex_init(&x->node[g].lock, NULL);
        pthread_cond_init(&x->node[g].turn, NULL);
        x->node[g].gff = x->node_gff + g * x->nl;
    }
    return EMA_OK;
}

/* The band from the data: the last line up to band_limit_hz where the force spectrum averaged
 * over the excitation nodes (each node's sum over its hits, normalised to its 0 Hz line) is
 * within pulse_drop_db of its 0 Hz level. Returns that line (>= 0); *short_lines is set when the
 * spectrum is still within the limit at the last line kept while fewer lines were kept than the
 * band may reach (the run must then be made with every line). */
static size_t band_from_force(run_ctx *x, int *short_lines)
{
    *short_lines = 0;
    ema_frf_report *rep = x->report;
    double df = x->fs / (double)x->L;
    size_t k_cap = (size_t)floor(rep->band_limit_hz / df + 1e-9);
    if (k_cap > x->nl - 1)
        k_cap = x->nl - 1;
    double *mean = ema_calloc(k_cap + 1, sizeof *mean);
    if (!mean)
        return k_cap;
    size_t ng = 0;
    for (size_t g = 0; g < x->n_groups; g++) {
        const node_sums *s = &x->node[g];
        if (s->count == 0 || !(s->gff[0] > 0))
            continue;
        for (size_t k = 0; k <= k_cap; k++)
            mean[k] += s->gff[k] / s->gff[0];
        ng++;
    }
    size_t k_hi = k_cap;
    if (ng > 0) {
        double lim = pow(10.0, -x->p->pulse_drop_db / 10.0);
        for (size_t k = 1; k <= k_cap; k++)
            if (mean[k] / (double)ng < lim) {
                k_hi = k - 1;
                rep->band_drop_hz = (double)k * df;
                break;
            }
        rep->band_edge_db = 10.0 * log10(fmax(mean[k_hi] / (double)ng, 1e-300));
        if (isnan(rep->band_drop_hz) && x->nl < x->nl_all)
            *short_lines = 1;
    }
    free(mean);
    return k_hi;
}

static void free_ctx(run_ctx *x)
{
    if (x->plan) {
        ema_fftw_lock();
        fftw_destroy_plan(x->plan);
        ema_fftw_unlock();
    }
    if (x->node && x->node_gff)
        for (size_t g = 0; g < x->n_groups; g++) {
            pthread_mutex_destroy(&x->node[g].lock);
            pthread_cond_destroy(&x->node[g].turn);
        }
    free(x->node);
    free(x->node_gff);
    ema_frf_set_free(x->acc);
    if (x->dfac)
        for (size_t j = 0; j < x->nr; j++)
            free(x->dfac[j]);
    free(x->dfac);
    free(x->wf);
    free(x->we);
    free(x->group_node);
    free(x->rec_group);
    free(x->rec_pos);
    free(x->resp_col);
    free(x->resp_factor);
    free(x->diff_order);
    pthread_mutex_destroy(&x->lock);
}

/* The FRF set of lines k_lo .. k_hi: the sums in x->acc turned into FRFs and coherence in place
 * and packed to the band's lines (every FRF's lines move down or stay, in order, so nothing is
 * overwritten before it is read); the set leaves x. */
static ema_status make_set(run_ctx *x, ema_estimator which, size_t k_lo, size_t k_hi,
                           ema_frf_set **out, ema_error *err)
{
    const ema_campaign *c = x->c;
    size_t nb = k_hi - k_lo + 1, nl = x->nl, nr = x->nr;
    ema_frf_set *set = x->acc;
    for (size_t g = 0; g < x->n_groups; g++) {
        const double *gff = x->node[g].gff;
        for (size_t j = 0; j < nr; j++) {
            size_t col = g * nr + j;
            double complex *h = set->h;
            double *coh = set->coherence;
            for (size_t q = 0; q < nb; q++) {
                size_t from = col * nl + k_lo + q, to = col * nb + q;
                double complex v;
                double cv;
                ema_frf_value(which, gff[k_lo + q], h[from], coh[from], &v, &cv);
                h[to] = v;
                coh[to] = cv;
            }
        }
    }
    double df = x->fs / (double)x->L;
    set->n_freq = nb;
    set->f0_hz = (double)k_lo * df;
    set->df_hz = df;
    set->type = c->frf_type;
    set->exp_window_tau_s = x->tau;
    set->band_drop_db = x->report->band_from_data ? x->p->pulse_drop_db : 0.0;
    for (size_t g = 0; g < x->n_groups; g++) {
        const ema_point *ep = ema_campaign_point(c, x->group_node[g]);
        for (size_t j = 0; j < nr; j++) {
            set->ref_node[g * nr + j] = x->group_node[g];
            set->ref_dir[g * nr + j] = ep ? ep->direction : EMA_DIR_RADIAL;
        }
    }
    size_t j = 0;
    for (size_t i = 0; i < c->n_channels; i++) {
        if (i == c->force_index)
            continue;
        for (size_t g = 0; g < x->n_groups; g++) {
            set->resp_node[g * nr + j] = c->channels[i].node;
            set->resp_dir[g * nr + j] = c->channels[i].direction;
        }
        j++;
    }
    ema_status st = ema_frf_set_set_points(set, c->points, c->n_points, err);
    if (st)
        return st;
    x->acc = NULL;
    *out = set;
    return EMA_OK;
}

/* Smallest coherence in the band per recording and response. */
static void coherence_report(run_ctx *x, const ema_frf_set *set)
{
    ema_frf_report *rep = x->report;
    size_t nl = set->n_freq, nr = x->nr;
    /* the lines in the band: one run of them, the frequency growing with the line */
    size_t k0 = nl, k1 = 0;
    for (size_t k = 0; k < nl; k++) {
        double f = ema_frf_set_freq(set, k);
        if (f > 0 && f >= rep->band_lo_hz - 1e-9 && f <= rep->band_hi_hz + 1e-9) {
            k0 = k < k0 ? k : k0;
            k1 = k + 1;
        }
    }
    for (size_t i = 0; i < x->c->n_recordings; i++) {
        size_t g = x->rec_group[i];
        int enough = x->node[g].count >= 2;
        double m = INFINITY;
        for (size_t j = 0; j < nr; j++) {
            double mj = INFINITY;
            const double *coh = set->coherence + (g * nr + j) * nl;
            for (size_t k = k0; k < k1; k++)
                mj = coh[k] < mj ? coh[k] : mj; /* fmin(mj, coh[k]): a NaN is passed over */
            if (j < 16)
                rep->recordings[i].min_coherence_resp[j] = enough && isfinite(mj) ? mj : NAN;
            m = fmin(m, mj);
        }
        rep->recordings[i].min_coherence = enough && isfinite(m) ? m : NAN;
    }
}

/* One run; all_lines: keep every line a band from the data may reach. *again is set when the
 * lines kept turned out too few for the band (nothing is returned then). */
static ema_status run_once(const ema_campaign *c, const ema_frf_run_options *opt, int all_lines,
                           ema_frf_set **out, ema_frf_report **report_out, int *again,
                           ema_error *err)
{
    *again = 0;
    run_ctx x;
    memset(&x, 0, sizeof x);
    pthread_mutex_init(&x.lock, NULL);
    x.c = c;
    x.opt = opt;
    x.p = &c->processing;
    ema_status st = EMA_OK;
    ema_estimator which = opt->estimator >= 0 ? (ema_estimator)opt->estimator
                                              : c->processing.estimator;
    worker_ws w0;
    memset(&w0, 0, sizeof w0);

    x.nr = c->n_channels - 1;
    x.resp_col = ema_calloc(x.nr, sizeof *x.resp_col);
    x.resp_factor = ema_calloc(x.nr, sizeof *x.resp_factor);
    x.diff_order = ema_calloc(x.nr, sizeof *x.diff_order);
    x.rec_group = ema_calloc(c->n_recordings, sizeof *x.rec_group);
    x.rec_pos = ema_calloc(c->n_recordings, sizeof *x.rec_pos);
    x.group_node = ema_calloc(c->n_recordings, sizeof *x.group_node);
    ema_frf_report *rep = ema_calloc(1, sizeof *rep);
    if (rep)
        rep->recordings = ema_calloc(c->n_recordings, sizeof *rep->recordings);
    if (!x.resp_col || !x.resp_factor || !x.diff_order || !x.rec_group || !x.rec_pos ||
        !x.group_node || !rep || !rep->recordings) {
        ema_frf_report_free(rep);
        free_ctx(&x);
        return ema_fail(err, EMA_ENOMEM, "out of memory");
    }
    x.report = rep;
    ema_prefault(rep->recordings, c->n_recordings * sizeof *rep->recordings);
    rep->n_recordings = c->n_recordings;
    for (size_t i = 0; i < c->n_recordings; i++) {
        ema_frf_recording_report *q = &rep->recordings[i];
        q->min_coherence = NAN;
        for (size_t j = 0; j < 16; j++)
            q->min_coherence_resp[j] = NAN;
    }
    int max_channel = 0;
    for (size_t i = 0, j = 0; i < c->n_channels; i++) {
        const ema_channel *ch = &c->channels[i];
        if (ch->channel > max_channel)
            max_channel = ch->channel;
        if (i == c->force_index) {
            x.force_col = (size_t)(ch->channel - 1);
            x.force_factor = ch->scale * ch->unit_factor;
            continue;
        }
        x.resp_col[j] = (size_t)(ch->channel - 1);
        x.resp_factor[j] = ch->scale * ch->unit_factor;
        x.diff_order[j] = diff_order_of(ch->quantity, c->frf_type);
        j++;
    }
    x.nch = (size_t)max_channel;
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

    /* The first recording settles the sample rate, the block and the windows; it is processed on
     * this thread while the workers take the others. */
    if ((st = load_recording(&x, 0, &w0.rb, err)) || (st = settle(&x, &w0, err)) ||
        (st = worker_blocks(&x, &w0, err)))
        goto done;
    /* one plan for every worker: the planner is not thread-safe, fftw_execute_dft_r2c is; every
     * block is allocated by fftw_alloc_real, so it has the alignment the plan was made for */
    ema_fftw_lock();
    x.plan = fftw_plan_dft_r2c_1d((int)x.L, w0.tb[0], w0.spec, FFTW_ESTIMATE);
    ema_fftw_unlock();
    if (!x.plan) {
        st = ema_fail(err, EMA_EINTERNAL, "FFTW could not make a plan of %zu points", x.L);
        goto done;
    }
    if (rep->band_from_data && !opt->full_band && !all_lines)
        x.nl = provisional_lines(&x, &w0);
    if ((st = alloc_sums(&x, err)))
        goto done;
    x.next = 1;
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    int nt = opt->n_threads > 0 ? opt->n_threads : (int)(ncpu > 0 ? ncpu : 1);
    if ((size_t)nt > c->n_recordings)
        nt = (int)c->n_recordings;
    if (nt > 64)
        nt = 64;
    pthread_t th[64];
    int started = 0;
    for (int t = 1; t < nt; t++)
        if (pthread_create(&th[started], NULL, worker, &x) == 0)
            started++;
    {
        ema_error e0;
        ema_error_clear(&e0);
        ema_status s0 = process_recording(&x, &w0, 0, &e0);
        if (!finish_recording(&x, &w0, 0, s0, &e0))
            work_loop(&x, &w0);
    }
    for (int t = 0; t < started; t++)
        pthread_join(th[t], NULL);
    rep->n_samples = x.n_samples;
    if (x.failed) {
        if (err)
            *err = x.err;
        st = x.err.status ? x.err.status : EMA_EINTERNAL;
        goto done;
    }
    if (x.n_nodata) {
        if (err) {
            *err = x.nodata;
            if (x.n_nodata > 1) {
                size_t l = strlen(err->detail);
                snprintf(err->detail + l, sizeof err->detail - l,
                         "; %zu more recordings without an accepted hit", x.n_nodata - 1);
            }
        }
        st = EMA_ENODATA;
        goto done;
    }
    {
        double df = x.fs / (double)x.L;
        size_t k_lo = (size_t)ceil(x.p->band_lo_hz / df - 1e-9), k_hi;
        if (rep->band_from_data) {
            int short_lines;
            k_hi = band_from_force(&x, &short_lines);
            if (short_lines) {
                *again = 1;
                goto done;
            }
            rep->band_hi_hz = (double)k_hi * df;
            if (k_hi < 4) {
                st = ema_fail(err, EMA_ENODATA,
                              "%s: the averaged force spectrum falls %g dB below its 0 Hz level "
                              "at %.4g Hz: too few lines for a band (pulses too long; give "
                              "processing.band_hz to analyse them anyway)",
                              c->path, x.p->pulse_drop_db, rep->band_drop_hz);
                goto done;
            }
        } else {
            k_hi = (size_t)floor(rep->band_hi_hz / df + 1e-9);
            if (k_hi > x.nl - 1)
                k_hi = x.nl - 1;
            rep->band_hi_hz = (double)k_hi * df;
        }
        rep->band_lo_hz = (double)k_lo * df;
        if (opt->full_band)
            k_lo = 0, k_hi = x.nl - 1;
        if ((st = make_set(&x, which, k_lo, k_hi, out, err)))
            goto done;
        coherence_report(&x, *out);
    }
done:
    worker_free(&w0, x.nr);
    free_ctx(&x);
    if (report_out)
        *report_out = rep;
    else
        ema_frf_report_free(rep);
    return st;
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
    int again;
    ema_frf_report *rep = NULL;
    ema_status st = run_once(c, opt, 0, out, &rep, &again, err);
    if (again) {
        /* the band reaches further than the first recording suggested: every line, once more */
        ema_frf_report_free(rep);
        rep = NULL;
        st = run_once(c, opt, 1, out, &rep, &again, err);
    }
    if (report_out)
        *report_out = rep;
    else
        ema_frf_report_free(rep);
    return st;
}
