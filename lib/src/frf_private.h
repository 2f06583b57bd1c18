/* Private helpers of the FRF stage: a recording reader that reuses its buffer and keeps the
 * frames interleaved (as libsndfile gives them), and the hit functions on strided channels.
 * Not installed. */
#ifndef EMA_FRF_PRIVATE_H
#define EMA_FRF_PRIVATE_H

#include <complex.h>
#include <math.h>
#include <stddef.h>
#include "ema/campaign.h"
#include "ema/hits.h"
#include "ema/status.h"

/* A recording held interleaved: channel c, frame k is data[k * n_channels + c]. The buffer is
 * kept between reads (cap samples) and grows as needed; ema_recbuf_free releases it. */
typedef struct ema_recbuf {
    double *data;
    size_t cap;          /* samples allocated */
    size_t n_frames;     /* frames read */
    int n_channels;
    double fs_hz;
    int is_float;        /* 1 for float/double sample formats */
    int bits;            /* bits per sample of integer formats, else 0 */
} ema_recbuf;

/* Read a whole recording into b (same checks and messages as ema_recording_read). */
ema_status ema_recbuf_read(ema_recbuf *b, const char *path, size_t max_frames, ema_error *err);

void ema_recbuf_free(ema_recbuf *b);

/* Ask the kernel to map the pages of a large fresh block (bytes from p) in one call instead of
 * one fault per page when loops first touch them: many times cheaper per page in a virtual
 * machine. No effect on the contents; nothing happens where the call is not available. */
void ema_prefault(void *p, size_t bytes);

/* bytes of uninitialised memory (free() releases it) for large arrays that are filled once: from
 * 256 KiB on, rounded up to whole 2 MiB pages, aligned to them, offered to the kernel as huge
 * pages and prefaulted (ema_prefault), so that a fresh block costs one fault per 2 MiB instead of
 * one per 4 KiB page (much more than the writes themselves in a virtual machine; a 2 MiB page
 * costs less than the 64 small pages of 256 KiB there). NULL when out of memory. */
void *ema_alloc_big(size_t bytes);

/* The largest magnitude of a channel over a span and how many samples have exactly it. */
typedef struct ema_extreme {
    double xmax;
    size_t ties;
} ema_extreme;

/* Fold the magnitudes |x[i * st]|, i < n, into e (start from {0, 0}; a span may be folded in
 * consecutive pieces, in order or not: the result is the same). Returns the largest of these n
 * magnitudes (0 for n = 0). Vectorised where SSE2 is available; exact either way. */
double ema_extreme_fold(ema_extreme *e, const double *x, size_t st, size_t n);

/* ema_extreme_fold of a channel that is copied at the same time: t[i] = ((x[i * st] - m) * s) *
 * w[i] (w NULL: without the last factor), i < n, and *peak raised to the largest |t[i]|. */
double ema_extreme_fold_copy(ema_extreme *e, const double *x, size_t st, size_t n, double m,
                             double s, const double *w, double *t, double *peak);

/* The same two without vector instructions, one sample at a time (for the tests: both must give
 * the same results to the bit). */
double ema_extreme_fold_scalar(ema_extreme *e, const double *x, size_t st, size_t n);
double ema_extreme_fold_copy_scalar(ema_extreme *e, const double *x, size_t st, size_t n,
                                    double m, double s, const double *w, double *t,
                                    double *peak);

/* ema_hits_find on channel samples x[k * stride], k < n, times scale (to newtons). */
ema_status ema_hits_find_strided(const double *x, size_t stride, double scale, size_t n,
                                 double fs_hz, const ema_processing *p, ema_hit *hits, size_t cap,
                                 size_t *n_found, ema_error *err);

/* The double-hit and overload checks of ema_hit_check_block over the `span` recorded frames of
 * a hit's block (from hit->block_start): channel c, frame k is chans[c][k * stride]; force_ch
 * is in raw sample values like the others. The caller checks the room. */
void ema_hit_check_span(ema_hit *hit, size_t span, const double *const *chans, size_t stride,
                        size_t n_ch, size_t force_ch, int bits, double fs_hz,
                        const ema_processing *p);

/* FRFs (and coherence, when coh is not NULL) of lines first .. first + n_lines - 1 from running
 * sums: gff[k], gxf[k + j * ld_sums], gxx[k + j * ld_sums] for response j < n_resp; h and coh get
 * line q of response j at [q + j * ld]. Lines without force or cross spectrum get 0. */
void ema_frf_from_sums(ema_estimator which, const double *gff, const double complex *gxf,
                       const double *gxx, size_t ld_sums, size_t first, size_t n_lines,
                       size_t n_resp, double complex *h, double *coh, size_t ld);

/* One line of an FRF and its coherence from the sums gff = sum |F|^2, gxf = sum X conj(F),
 * gxx = sum |X|^2 (0 and 0 without force or cross spectrum). */
static inline void ema_frf_value(ema_estimator which, double gff, double complex gxf, double gxx,
                                 double complex *h, double *coh)
{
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
    *h = v;
    double c = gff > 0 && gxx > 0 ? a2 / (gff * gxx) : 0.0;
    *coh = c > 1.0 ? 1.0 : c;
}

/* Largest n <= max whose only prime factors are 2, 3, 5 and 7 (FFT lengths FFTW does fast);
 * 0 if max is 0. */
size_t ema_fft_smooth_below(size_t max);

#endif
