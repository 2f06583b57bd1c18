/* Reading recordings with libsndfile, file or memory image. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sndfile.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "ema/recording.h"
#include "frf_private.h"
#include "internal.h"

void ema_recording_free(ema_recording *r)
{
    if (!r)
        return;
    free(r->data);
    free(r);
}

void ema_prefault(void *p, size_t bytes)
{
#if defined(__linux__) && defined(MADV_POPULATE_WRITE)
    long page = sysconf(_SC_PAGESIZE);
    if (page <= 0 || bytes < 16 * (size_t)page)
        return;
    uintptr_t a = ((uintptr_t)p + (uintptr_t)page - 1) & ~((uintptr_t)page - 1);
    uintptr_t b = ((uintptr_t)p + bytes) & ~((uintptr_t)page - 1);
    if (b > a)
        (void)madvise((void *)a, b - a, MADV_POPULATE_WRITE);
#else
    (void)p;
    (void)bytes;
#endif
}

/* Large blocks are aligned to this (the size of a transparent huge page on x86-64 and arm64). */
#define BIG_ALIGN ((size_t)2 << 20)

void *ema_alloc_big(size_t bytes)
{
    if (bytes < BIG_ALIGN / 8) {
        void *p = malloc(bytes ? bytes : 1);
        if (p)
            ema_prefault(p, bytes);
        return p;
    }
    /* whole huge pages: at most one more than the block needs */
    if (bytes > SIZE_MAX - BIG_ALIGN)
        return NULL;
    size_t whole = (bytes + BIG_ALIGN - 1) & ~(BIG_ALIGN - 1);
    void *p = NULL;
    if (posix_memalign(&p, BIG_ALIGN, whole) != 0)
        return NULL;
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    (void)madvise(p, whole, MADV_HUGEPAGE);
#endif
    ema_prefault(p, whole);
    return p;
}

/* Any non-finite value among v[0..n)? Exponent bits all ones: (u & E) + 2^52 carries into the
 * sign bit exactly then. Four independent accumulators, integer operations only. */
static int any_nonfinite(const double *v, size_t n)
{
    const uint64_t E = 0x7ff0000000000000ULL, one = 0x0010000000000000ULL;
    uint64_t b0 = 0, b1 = 0, b2 = 0, b3 = 0;
    size_t k = 0;
    for (; k + 4 <= n; k += 4) {
        uint64_t u0, u1, u2, u3;
        memcpy(&u0, &v[k], 8);
        memcpy(&u1, &v[k + 1], 8);
        memcpy(&u2, &v[k + 2], 8);
        memcpy(&u3, &v[k + 3], 8);
        b0 |= (u0 & E) + one;
        b1 |= (u1 & E) + one;
        b2 |= (u2 & E) + one;
        b3 |= (u3 & E) + one;
    }
    for (; k < n; k++) {
        uint64_t u;
        memcpy(&u, &v[k], 8);
        b0 |= (u & E) + one;
    }
    return ((b0 | b1 | b2 | b3) >> 63) != 0;
}

/* f[0..n) widened to d[0..n); 1 when one of them is not finite (f - f is +0 exactly for a finite
 * f, NaN otherwise: the bits of every difference are or-ed). */
static int widen_floats(const float *f, size_t n, double *d)
{
    size_t i = 0;
    int bad = 0;
#if defined(__SSE2__)
    __m128 acc = _mm_setzero_ps();
    for (; i + 4 <= n; i += 4) {
        __m128 v = _mm_loadu_ps(f + i);
        acc = _mm_or_ps(acc, _mm_sub_ps(v, v));
        _mm_storeu_pd(d + i, _mm_cvtps_pd(v));
        _mm_storeu_pd(d + i + 2, _mm_cvtps_pd(_mm_movehl_ps(v, v)));
    }
    bad = _mm_movemask_epi8(_mm_cmpeq_epi32(_mm_castps_si128(acc), _mm_setzero_si128())) != 0xffff;
#endif
    for (; i < n; i++) {
        d[i] = f[i];
        bad |= !isfinite(f[i]);
    }
    return bad;
}

/* Up to want frames of a float file through the staging buffer (stage_frames frames), widened
 * into dst; *bad set when a sample is not finite. Frames read. */
static size_t read_floats(SNDFILE *sf, size_t nch, double *dst, size_t want, float *stage,
                          size_t stage_frames, int *bad)
{
    size_t done = 0;
    while (done < want) {
        size_t m = want - done < stage_frames ? want - done : stage_frames;
        sf_count_t got = sf_readf_float(sf, stage, (sf_count_t)m);
        if (got <= 0)
            break;
        *bad |= widen_floats(stage, (size_t)got * nch, dst + done * nch);
        done += (size_t)got;
        if ((size_t)got < m)
            break;
    }
    return done;
}

/* Read every frame of sf into b (interleaved), growing b's buffer with the data actually read:
 * a header is trusted with an allocation only as far as the file's size (file_bytes, 0 unknown)
 * makes it plausible. */
static ema_status read_into(SNDFILE *sf, const SF_INFO *info, const char *name, size_t max_frames,
                            size_t file_bytes, ema_recbuf *b, ema_error *err)
{
    b->n_frames = 0;
    if (info->channels < 1 || info->channels > 1024)
        return ema_fail(err, EMA_EFORMAT, "%s: %d channels: expected 1 to 1024", name,
                        info->channels);
    if (!(info->samplerate > 0))
        return ema_fail(err, EMA_EFORMAT, "%s: sample rate %d: expected > 0", name,
                        info->samplerate);
    if (max_frames == 0)
        max_frames = (size_t)1 << 28;
    size_t nch = (size_t)info->channels;
    /* at least 64 Ki samples whatever the channel count the header claims */
    size_t cap = b->cap / nch, n = 0;
    /* the declared length, when at most 8 samples per byte of the file (compressed formats
     * included), sizes the buffer at once instead of by doubling */
    size_t declared = info->frames > 0 && (uint64_t)info->frames < (uint64_t)max_frames &&
                              (uint64_t)info->frames * nch / 8 <= (uint64_t)file_bytes
                          ? (size_t)info->frames + 1
                          : 0;
    if (cap < 64 || cap < 65536 / nch || cap < declared) {
        cap = 65536 / nch < 64 ? 64 : 65536 / nch;
        if (cap < declared)
            cap = declared;
        if (cap > max_frames)
            cap = max_frames;
        /* nothing to keep: a fresh block (see ema_alloc_big) */
        free(b->data);
        b->cap = 0;
        b->data = ema_alloc_big(cap * nch * sizeof *b->data);
        if (!b->data)
            return ema_fail(err, EMA_ENOMEM, "%s: out of memory", name);
        b->cap = cap * nch;
    }
    if (cap > max_frames)
        cap = max_frames;
    /* The header's frame count only sizes the requests (libsndfile zeroes whatever part of a
     * request lies past the end of the file): exactly that many, then one frame to find the end;
     * when it is wrong, chunks of 4096 frames. */
    size_t hint = info->frames > 0 && (uint64_t)info->frames < (uint64_t)max_frames
                      ? (size_t)info->frames
                      : 0;
    /* Float samples are read as floats and widened here (exactly what sf_readf_double gives,
     * at a fraction of its cost), non-finite ones noticed on the way; integer samples are read as
     * doubles, normalised by libsndfile, and are finite by construction. */
    int sub = info->format & SF_FORMAT_SUBMASK;
    int integer = sub == SF_FORMAT_PCM_S8 || sub == SF_FORMAT_PCM_U8 || sub == SF_FORMAT_PCM_16 ||
                  sub == SF_FORMAT_PCM_24 || sub == SF_FORMAT_PCM_32;
    size_t stage_frames = 16384 / nch ? 16384 / nch : 1;
    float *stage = sub == SF_FORMAT_FLOAT ? malloc(stage_frames * nch * sizeof *stage) : NULL;
    if (sub == SF_FORMAT_FLOAT && !stage)
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", name);
    int bad = 0;
    for (;;) {
        if (n == cap) {
            if (cap >= max_frames) {
                free(stage);
                return ema_fail(err, EMA_ENOMEM, "%s: more than %zu frames: too long", name,
                                max_frames);
            }
            size_t ncap = cap * 2 > max_frames ? max_frames : cap * 2;
            double *t = realloc(b->data, ncap * nch * sizeof *t);
            if (!t) {
                free(stage);
                return ema_fail(err, EMA_ENOMEM, "%s: out of memory", name);
            }
            b->data = t;
            b->cap = ncap * nch;
            cap = ncap;
        }
        size_t want = hint == 0 ? 4096 : n < hint ? hint - n : n == hint ? 1 : 4096;
        if (want > cap - n)
            want = cap - n;
        size_t got;
        if (stage) {
            got = read_floats(sf, nch, b->data + n * nch, want, stage, stage_frames, &bad);
        } else {
            sf_count_t g = sf_readf_double(sf, b->data + n * nch, (sf_count_t)want);
            got = g > 0 ? (size_t)g : 0;
        }
        if (got == 0)
            break;
        n += got;
    }
    free(stage);
    if (sf_error(sf) != SF_ERR_NO_ERROR)
        return ema_fail(err, EMA_EFORMAT, "%s: read error: %s", name, sf_strerror(sf));
    if (n == 0)
        return ema_fail(err, EMA_EFORMAT, "%s: no samples (empty or header-only file)", name);
    if (sub == SF_FORMAT_FLOAT ? bad : !integer && any_nonfinite(b->data, n * nch))
        for (size_t k = 0; k < n; k++)
            for (size_t c = 0; c < nch; c++) {
                double v = b->data[k * nch + c];
                if (!isfinite(v))
                    return ema_fail(err, EMA_EFORMAT, "%s: channel %zu, frame %zu: %s sample",
                                    name, c + 1, k, isnan(v) ? "NaN" : "infinite");
            }
    b->is_float = sub == SF_FORMAT_FLOAT || sub == SF_FORMAT_DOUBLE;
    switch (sub) {
    case SF_FORMAT_PCM_S8:
    case SF_FORMAT_PCM_U8: b->bits = 8; break;
    case SF_FORMAT_PCM_16: b->bits = 16; break;
    case SF_FORMAT_PCM_24: b->bits = 24; break;
    case SF_FORMAT_PCM_32: b->bits = 32; break;
    default: b->bits = 0;
    }
    b->n_frames = n;
    b->n_channels = info->channels;
    b->fs_hz = info->samplerate;
    return EMA_OK;
}

void ema_recbuf_free(ema_recbuf *b)
{
    if (!b)
        return;
    free(b->data);
    memset(b, 0, sizeof *b);
}

/* Open path for reading; errors say whether it is missing or not a sound file. */
static ema_status open_file(const char *path, SF_INFO *info, SNDFILE **out, ema_error *err)
{
    memset(info, 0, sizeof *info);
    *out = sf_open(path, SFM_READ, info);
    if (!*out) {
        FILE *fp = fopen(path, "rb");
        if (!fp)
            return ema_fail(err, EMA_EIO, "%s: cannot open", path);
        fclose(fp);
        return ema_fail(err, EMA_EFORMAT, "%s: not a readable sound file: %s", path,
                        sf_strerror(NULL));
    }
    /* Float files are read as stored; integer files normalised to [-1, 1). */
    sf_command(*out, SFC_SET_NORM_DOUBLE, NULL, SF_TRUE);
    return EMA_OK;
}

/* Size of an open file in bytes (0 if unknown). */
static size_t file_size(const char *path)
{
    struct stat sb;
    return stat(path, &sb) == 0 && sb.st_size > 0 ? (size_t)sb.st_size : 0;
}

ema_status ema_recbuf_read(ema_recbuf *b, const char *path, size_t max_frames, ema_error *err)
{
    SF_INFO info;
    SNDFILE *sf;
    ema_status st0 = open_file(path, &info, &sf, err);
    if (st0)
        return st0;
    ema_status st = read_into(sf, &info, path, max_frames, file_size(path), b, err);
    sf_close(sf);
    return st;
}

/* A recording (deinterleaved) from what read_into read. */
static ema_status read_all(SNDFILE *sf, const SF_INFO *info, const char *name, size_t max_frames,
                           size_t file_bytes, ema_recording **out, ema_error *err)
{
    ema_recbuf b;
    memset(&b, 0, sizeof b);
    ema_status st = read_into(sf, info, name, max_frames, file_bytes, &b, err);
    if (st) {
        ema_recbuf_free(&b);
        return st;
    }
    size_t n = b.n_frames, nch = (size_t)b.n_channels;
    ema_recording *r = ema_calloc(1, sizeof *r);
    double *data = malloc(n * nch * sizeof *data); /* every value is written below */
    if (!r || !data) {
        free(r);
        free(data);
        ema_recbuf_free(&b);
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", name);
    }
    for (size_t k = 0; k < n; k++)
        for (size_t c = 0; c < nch; c++)
            data[k + c * n] = b.data[k * nch + c];
    r->is_float = b.is_float;
    r->bits = b.bits;
    r->n_frames = n;
    r->n_channels = b.n_channels;
    r->fs_hz = b.fs_hz;
    r->data = data;
    ema_recbuf_free(&b);
    *out = r;
    return EMA_OK;
}

ema_status ema_recording_read(const char *path, size_t max_frames, ema_recording **out,
                              ema_error *err)
{
    *out = NULL;
    SF_INFO info;
    SNDFILE *sf;
    ema_status st0 = open_file(path, &info, &sf, err);
    if (st0)
        return st0;
    ema_status st = read_all(sf, &info, path, max_frames, file_size(path), out, err);
    sf_close(sf);
    return st;
}

typedef struct {
    const unsigned char *buf;
    sf_count_t len, pos;
} memfile;

static sf_count_t mem_len(void *u)
{
    return ((memfile *)u)->len;
}

static sf_count_t mem_seek(sf_count_t off, int whence, void *u)
{
    memfile *m = u;
    sf_count_t p = whence == SEEK_SET ? off : whence == SEEK_CUR ? m->pos + off : m->len + off;
    if (p < 0 || p > m->len)
        return -1;
    m->pos = p;
    return p;
}

static sf_count_t mem_read(void *ptr, sf_count_t count, void *u)
{
    memfile *m = u;
    if (count < 0)
        return 0;
    sf_count_t left = m->len - m->pos;
    if (count > left)
        count = left;
    if (count > 0)
        memcpy(ptr, m->buf + m->pos, (size_t)count);
    m->pos += count;
    return count;
}

static sf_count_t mem_write(const void *ptr, sf_count_t count, void *u)
{
    return 0;
}

static sf_count_t mem_tell(void *u)
{
    return ((memfile *)u)->pos;
}

ema_status ema_recording_read_memory(const void *buf, size_t len, const char *name,
                                     size_t max_frames, ema_recording **out, ema_error *err)
{
    *out = NULL;
    memfile m = {buf, (sf_count_t)len, 0};
    SF_VIRTUAL_IO vio = {mem_len, mem_seek, mem_read, mem_write, mem_tell};
    SF_INFO info;
    memset(&info, 0, sizeof info);
    SNDFILE *sf = sf_open_virtual(&vio, SFM_READ, &info, &m);
    if (!sf)
        return ema_fail(err, EMA_EFORMAT, "%s: not a readable sound file: %s", name,
                        sf_strerror(NULL));
    sf_command(sf, SFC_SET_NORM_DOUBLE, NULL, SF_TRUE);
    ema_status st = read_all(sf, &info, name, max_frames, len, out, err);
    sf_close(sf);
    return st;
}
