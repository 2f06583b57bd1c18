/* Hit detection and block checks. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "ema/hits.h"
#include "frf_private.h"
#include "internal.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

/* ---- largest magnitudes ----------------------------------------------------------------------
 * A span is taken in pieces of EXT_PIECE frames: the largest magnitude of a piece is found first
 * (vector instructions where available), and its samples are counted only when that magnitude
 * reaches the largest so far, which after the first pieces of a hit's block is rare. */
#define EXT_PIECE 256

static size_t count_abs(const double *x, size_t st, size_t n, double v)
{
    size_t c = 0;
    for (size_t i = 0; i < n; i++)
        c += fabs(x[i * st]) == v;
    return c;
}

static void fold_piece(ema_extreme *e, const double *x, size_t st, size_t n, double pmax)
{
    if (pmax > e->xmax) {
        e->xmax = pmax;
        e->ties = count_abs(x, st, n, pmax);
    } else if (pmax == e->xmax) {
        e->ties += count_abs(x, st, n, pmax);
    }
}

static double max_abs_scalar(const double *x, size_t st, size_t n)
{
    double m = 0;
    for (size_t i = 0; i < n; i++) {
        double a = fabs(x[i * st]);
        m = a > m ? a : m;
    }
    return m;
}

static double copy_scalar(const double *x, size_t st, size_t n, double m, double s,
                          const double *w, double *t, double *peak)
{
    double xm = 0, pk = *peak;
    for (size_t i = 0; i < n; i++) {
        double r = x[i * st], a = fabs(r), v = (r - m) * s;
        if (w)
            v *= w[i];
        t[i] = v;
        xm = a > xm ? a : xm;
        pk = fabs(v) > pk ? fabs(v) : pk;
    }
    *peak = pk;
    return xm;
}

#if defined(__SSE2__)
static inline __m128d abs_pd(__m128d v)
{
    return _mm_and_pd(v, _mm_castsi128_pd(_mm_set1_epi64x(INT64_MAX)));
}

static inline double hmax_pd(__m128d v)
{
    double a = _mm_cvtsd_f64(v), b = _mm_cvtsd_f64(_mm_unpackhi_pd(v, v));
    return a > b ? a : b;
}

/* x[i st] and x[(i + 1) st] */
static inline __m128d load2(const double *x, size_t st)
{
    return _mm_loadh_pd(_mm_load_sd(x), x + st);
}

/* The magnitudes are never NaN (the samples are finite; a product that overflows is an infinity),
 * so maxpd is the scalar a > m ? a : m. */
static double max_abs_vec(const double *x, size_t st, size_t n)
{
    __m128d m0 = _mm_setzero_pd(), m1 = _mm_setzero_pd();
    size_t i = 0;
    if (st == 1)
        for (; i + 4 <= n; i += 4) {
            m0 = _mm_max_pd(m0, abs_pd(_mm_loadu_pd(x + i)));
            m1 = _mm_max_pd(m1, abs_pd(_mm_loadu_pd(x + i + 2)));
        }
    else
        for (; i + 4 <= n; i += 4) {
            const double *q = x + i * st;
            m0 = _mm_max_pd(m0, abs_pd(load2(q, st)));
            m1 = _mm_max_pd(m1, abs_pd(load2(q + 2 * st, st)));
        }
    double m = hmax_pd(_mm_max_pd(m0, m1)), r = max_abs_scalar(x + i * st, st, n - i);
    return r > m ? r : m;
}

static double copy_vec(const double *x, size_t st, size_t n, double m, double s,
                       const double *w, double *t, double *peak)
{
    const __m128d mv = _mm_set1_pd(m), sv = _mm_set1_pd(s);
    __m128d x0 = _mm_setzero_pd(), x1 = _mm_setzero_pd(), p0 = _mm_set1_pd(*peak), p1 = p0;
    size_t i = 0;
    if (w)
        for (; i + 4 <= n; i += 4) {
            const double *q = x + i * st;
            __m128d r0 = load2(q, st), r1 = load2(q + 2 * st, st);
            __m128d v0 = _mm_mul_pd(_mm_mul_pd(_mm_sub_pd(r0, mv), sv), _mm_loadu_pd(w + i));
            __m128d v1 = _mm_mul_pd(_mm_mul_pd(_mm_sub_pd(r1, mv), sv), _mm_loadu_pd(w + i + 2));
            _mm_storeu_pd(t + i, v0);
            _mm_storeu_pd(t + i + 2, v1);
            x0 = _mm_max_pd(x0, abs_pd(r0));
            x1 = _mm_max_pd(x1, abs_pd(r1));
            p0 = _mm_max_pd(p0, abs_pd(v0));
            p1 = _mm_max_pd(p1, abs_pd(v1));
        }
    else
        for (; i + 4 <= n; i += 4) {
            const double *q = x + i * st;
            __m128d r0 = load2(q, st), r1 = load2(q + 2 * st, st);
            __m128d v0 = _mm_mul_pd(_mm_sub_pd(r0, mv), sv);
            __m128d v1 = _mm_mul_pd(_mm_sub_pd(r1, mv), sv);
            _mm_storeu_pd(t + i, v0);
            _mm_storeu_pd(t + i + 2, v1);
            x0 = _mm_max_pd(x0, abs_pd(r0));
            x1 = _mm_max_pd(x1, abs_pd(r1));
            p0 = _mm_max_pd(p0, abs_pd(v0));
            p1 = _mm_max_pd(p1, abs_pd(v1));
        }
    double pk = hmax_pd(_mm_max_pd(p0, p1)), xm = hmax_pd(_mm_max_pd(x0, x1));
    double r = copy_scalar(x + i * st, st, n - i, m, s, w ? w + i : NULL, t + i, &pk);
    *peak = pk;
    return r > xm ? r : xm;
}
#else
#define max_abs_vec max_abs_scalar
#define copy_vec copy_scalar
#endif

/* Frames of the force tested at once for the quiet part between hits, and how many such runs
 * keep their largest magnitude from the first pass (on the stack; later ones are measured again
 * when needed). */
#define QUIET_RUN 64
#define QUIET_KEPT 2048

static double fold(ema_extreme *e, const double *x, size_t st, size_t n,
                   double (*maxf)(const double *, size_t, size_t))
{
    double all = 0;
    for (size_t i = 0; i < n; i += EXT_PIECE) {
        size_t len = n - i < EXT_PIECE ? n - i : EXT_PIECE;
        double pm = maxf(x + i * st, st, len);
        fold_piece(e, x + i * st, st, len, pm);
        all = pm > all ? pm : all;
    }
    return all;
}

static double fold_copy(ema_extreme *e, const double *x, size_t st, size_t n, double m, double s,
                        const double *w, double *t, double *peak,
                        double (*copyf)(const double *, size_t, size_t, double, double,
                                        const double *, double *, double *))
{
    double all = 0;
    for (size_t i = 0; i < n; i += EXT_PIECE) {
        size_t len = n - i < EXT_PIECE ? n - i : EXT_PIECE;
        double pm = copyf(x + i * st, st, len, m, s, w ? w + i : NULL, t + i, peak);
        fold_piece(e, x + i * st, st, len, pm);
        all = pm > all ? pm : all;
    }
    return all;
}

double ema_extreme_fold(ema_extreme *e, const double *x, size_t st, size_t n)
{
    return fold(e, x, st, n, max_abs_vec);
}

double ema_extreme_fold_scalar(ema_extreme *e, const double *x, size_t st, size_t n)
{
    return fold(e, x, st, n, max_abs_scalar);
}

double ema_extreme_fold_copy(ema_extreme *e, const double *x, size_t st, size_t n, double m,
                             double s, const double *w, double *t, double *peak)
{
    return fold_copy(e, x, st, n, m, s, w, t, peak, copy_vec);
}

double ema_extreme_fold_copy_scalar(ema_extreme *e, const double *x, size_t st, size_t n,
                                    double m, double s, const double *w, double *t,
                                    double *peak)
{
    return fold_copy(e, x, st, n, m, s, w, t, peak, copy_scalar);
}

const char *ema_hit_verdict_name(ema_hit_verdict v)
{
    switch (v) {
    case EMA_HIT_OK: return "accepted";
    case EMA_HIT_DOUBLE: return "double hit";
    case EMA_HIT_OVERLOAD: return "overload";
    case EMA_HIT_PULSE_TOO_LONG: return "pulse too long for the band";
    case EMA_HIT_NOT_DECAYED: return "response not decayed";
    case EMA_HIT_NO_ROOM: return "block does not fit";
    case EMA_HIT_NOT_AT_REST: return "response not at rest";
    }
    return "unknown";
}

void ema_hit_reject(ema_hit *h, ema_hit_verdict v, const char *fmt, ...)
{
    if (!h || h->verdict != EMA_HIT_OK)
        return;
    h->verdict = v;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(h->reason, sizeof h->reason, fmt, ap);
    va_end(ap);
}

/* Extent of the pulse around frame `peak`: where |f| >= frac |f[peak]| (f[k * s]). */
static void pulse_extent(const double *f, size_t s, size_t n, size_t peak, double frac,
                         size_t *start, size_t *end)
{
    double lim = frac * fabs(f[peak * s]);
    size_t a = peak, b = peak + 1;
    while (a > 0 && fabs(f[(a - 1) * s]) >= lim)
        a--;
    while (b < n && fabs(f[b * s]) >= lim)
        b++;
    *start = a;
    *end = b;
}

ema_status ema_hits_find(const double *force, size_t n, double fs_hz, const ema_processing *p,
                         ema_hit *hits, size_t cap, size_t *n_found, ema_error *err)
{
    return ema_hits_find_strided(force, 1, 1.0, n, fs_hz, p, hits, cap, n_found, err);
}

ema_status ema_hits_find_strided(const double *force, size_t st, double scale, size_t n,
                                 double fs_hz, const ema_processing *p, ema_hit *hits, size_t cap,
                                 size_t *n_found, ema_error *err)
{
    *n_found = 0;
    if (!(fs_hz > 0) || n == 0)
        return ema_fail(err, EMA_EINVAL, "empty force signal");
    /* the largest magnitude of every QUIET_RUN frames (of the first QUIET_KEPT such runs): the
     * largest of all, and where the force is quiet between hits */
    double run_max[QUIET_KEPT], fpeak = 0;
    for (size_t q = 0; q * QUIET_RUN < n; q++) {
        size_t len = n - q * QUIET_RUN < QUIET_RUN ? n - q * QUIET_RUN : QUIET_RUN;
        double m = max_abs_vec(force + q * QUIET_RUN * st, st, len);
        if (q < QUIET_KEPT)
            run_max[q] = m;
        fpeak = m > fpeak ? m : fpeak;
    }
    if (!(fpeak > 0))
        return ema_fail(err, EMA_ENODATA, "force channel is zero everywhere: no hit");
    double thr = p->trigger_level * fpeak;
    size_t pre = (size_t)llround(p->pretrigger_s * fs_hz);
    size_t count = 0;
    size_t k = 0;
    size_t last_end = 0;
    double last_width = 0;
    int have_last = 0;
    while (k < n) {
        /* the quiet part between hits: a run of QUIET_RUN frames at a time from a run's start */
        while (k < n) {
            size_t q = k / QUIET_RUN;
            if (k % QUIET_RUN == 0 &&
                (q < QUIET_KEPT ? run_max[q]
                                : max_abs_vec(force + k * st, st,
                                              n - k < QUIET_RUN ? n - k : QUIET_RUN)) < thr)
                k += QUIET_RUN;
            else if (fabs(force[k * st]) < thr)
                k++;
            else
                break;
        }
        if (k > n)
            k = n;
        if (k >= n)
            break;
        size_t trig = k;
        /* peak: largest |f| until the force falls back below the trigger level */
        size_t peak = k;
        while (k < n && fabs(force[k * st]) >= thr) {
            if (fabs(force[k * st]) > fabs(force[peak * st]))
                peak = k;
            k++;
        }
        size_t ps, pe;
        pulse_extent(force, st, n, peak, 0.02, &ps, &pe);
        if (pe > k)
            k = pe;
        double width = (double)(pe - ps);
        double group_gap = fmax(0.05 * fs_hz, 20.0 * (have_last ? last_width : width));
        if (have_last && (double)(trig - last_end) < group_gap) {
            /* a pulse shortly after the previous one: the previous hit is a double hit */
            ema_hit *prev = count - 1 < cap ? &hits[count - 1] : NULL;
            if (prev)
                ema_hit_reject(prev, EMA_HIT_DOUBLE,
                               "double hit: second pulse %.1f ms after the first, %.0f %% of its "
                               "peak",
                               1e3 * (double)(peak - prev->peak) / fs_hz,
                               100.0 * fabs(force[peak * st] * scale) / fabs(prev->peak_n));
            last_end = pe;
            continue;
        }
        if (count < cap) {
            ema_hit *h = &hits[count];
            memset(h, 0, sizeof *h);
            h->trigger = trig;
            h->peak = peak;
            h->pulse_start = ps;
            h->pulse_end = pe;
            h->peak_n = force[peak * st] * scale;
            h->block_start = trig > pre ? trig - pre : 0;
            h->lead_zeros = trig > pre ? 0 : pre - trig;
            h->verdict = EMA_HIT_OK;
        }
        count++;
        last_end = pe;
        last_width = width;
        have_last = 1;
    }
    *n_found = count;
    if (count == 0)
        return ema_fail(err, EMA_ENODATA, "no hit found");
    return EMA_OK;
}

size_t ema_hits_max_block(const ema_hit *hits, size_t n_hits, size_t n_frames)
{
    size_t best = (size_t)-1;
    for (size_t i = 0; i < n_hits; i++) {
        size_t stop = i + 1 < n_hits ? hits[i + 1].block_start : n_frames;
        size_t len = stop > hits[i].block_start ? stop - hits[i].block_start : 0;
        if (len < best)
            best = len;
    }
    return n_hits ? best : 0;
}

void ema_hit_check_block(ema_hit *h, size_t block_len, const double *const *chans, size_t n_ch,
                         size_t force_ch, size_t n, int bits, double fs_hz,
                         const ema_processing *p)
{
    h->block_len = block_len;
    size_t span = block_len > h->lead_zeros ? block_len - h->lead_zeros : 0;
    if (h->block_start + span > n) {
        ema_hit_reject(h, EMA_HIT_NO_ROOM,
               "block of %.3f s from %.3f s runs past the end of the recording (%.3f s)",
               (double)block_len / fs_hz, (double)h->block_start / fs_hz, (double)n / fs_hz);
        return;
    }
    ema_hit_check_span(h, span, chans, 1, n_ch, force_ch, bits, fs_hz, p);
}

void ema_hit_check_span(ema_hit *h, size_t span, const double *const *chans, size_t st,
                        size_t n_ch, size_t force_ch, int bits, double fs_hz,
                        const ema_processing *p)
{
    const double *f = chans[force_ch] + h->block_start * st;
    size_t pe = h->pulse_end - h->block_start;
    /* the peak in raw sample values: the force channel is not scaled here */
    double lim = p->double_hit_level * fabs(f[(h->peak - h->block_start) * st]);
    for (size_t k = pe; k < span; k++)
        if (fabs(f[k * st]) > lim) {
            ema_hit_reject(h, EMA_HIT_DOUBLE,
                   "double hit: second pulse %.1f ms after the first, %.0f %% of its peak",
                   1e3 * (double)(k + h->block_start - h->peak) / fs_hz,
                   100.0 * p->double_hit_level * fabs(f[k * st]) / lim);
            break;
        }
    double full = bits > 0 ? 1.0 - 2.0 * ldexp(1.0, -(bits - 1)) : INFINITY;
    double lsb = bits > 0 ? ldexp(1.0, -(bits - 1)) : 0.0;
    for (size_t c = 0; c < n_ch; c++) {
        const double *x = chans[c] + h->block_start * st;
        /* largest magnitude and how many samples have exactly it, in one pass */
        double xmax = 0;
        size_t at = 0, ties = 0;
        for (size_t k = 0; k < span; k++) {
            double a = fabs(x[k * st]);
            if (a > xmax)
                xmax = a, at = k, ties = 1;
            else if (a == xmax)
                ties++;
        }
        if (!(xmax > 0))
            continue;
        if (xmax >= full) {
            ema_hit_reject(h, EMA_HIT_OVERLOAD, "overload: channel %zu reaches full scale at %.4f s",
                   c + 1, (double)(h->block_start + at) / fs_hz);
            return;
        }
        /* clipping leaves several samples at exactly the largest magnitude; with integer data
         * only above 256 LSB, where quantisation alone rarely makes such ties */
        if (xmax < 256.0 * lsb)
            continue;
        if (ties >= 3) {
            ema_hit_reject(h, EMA_HIT_OVERLOAD,
                   "overload: channel %zu clipped (%zu samples at %.6g) from %.4f s", c + 1, ties,
                   x[at * st], (double)(h->block_start + at) / fs_hz);
            return;
        }
    }
}

size_t ema_fft_smooth_below(size_t max)
{
    for (size_t m = max; m > 0; m--) {
        size_t r = m;
        static const size_t primes[4] = {2, 3, 5, 7};
        for (int i = 0; i < 4; i++)
            while (r % primes[i] == 0)
                r /= primes[i];
        if (r == 1)
            return m;
    }
    return 0;
}
