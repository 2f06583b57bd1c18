/* The recording reader: sample values and scaling of every integer and float format, the
 * deinterleaved layout, reading in chunks to the real end of the data, the frame cap, non-finite
 * samples and broken files, from a file and from memory.
 * The WAV files are built byte by byte here (RIFF header, fmt chunk, data chunk), so the expected
 * values come from the bytes written, not from libsndfile; the FLAC file is written with
 * libsndfile from known integer samples. */
#include <stdint.h>
#include <string.h>
#include <sys/stat.h>
#include <sndfile.h>

#include "ema_test.h"
#include "ema/recording.h"

static char dir[256];

static int setup(void **state)
{
    (void)state;
    return ema_test_tmpdir(dir, sizeof dir) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* ---- a WAV writer ---------------------------------------------------------------------- */

typedef struct {
    unsigned char *b;
    size_t n, cap;
} bytes;

static void put(bytes *o, const void *p, size_t n)
{
    if (o->n + n > o->cap) {
        o->cap = 2 * (o->n + n) + 64;
        o->b = realloc(o->b, o->cap);
        assert_non_null(o->b);
    }
    memcpy(o->b + o->n, p, n);
    o->n += n;
}

static void put_le(bytes *o, uint64_t v, int nbytes)
{
    unsigned char c[8];
    for (int i = 0; i < nbytes; i++)
        c[i] = (unsigned char)(v >> (8 * i));
    put(o, c, (size_t)nbytes);
}

/* RIFF/WAVE header with a 16-byte fmt chunk (tag 1 = integer PCM, 3 = IEEE float) and the
 * data chunk's header declaring data_bytes; the samples follow with put_le(). */
static void wav_header(bytes *o, int tag, int channels, int rate, int bits, uint32_t data_bytes)
{
    put(o, "RIFF", 4);
    put_le(o, 36 + (uint64_t)data_bytes, 4);
    put(o, "WAVEfmt ", 8);
    put_le(o, 16, 4);
    put_le(o, (uint64_t)tag, 2);
    put_le(o, (uint64_t)channels, 2);
    put_le(o, (uint64_t)rate, 4);
    put_le(o, (uint64_t)rate * (uint64_t)channels * (uint64_t)bits / 8, 4);
    put_le(o, (uint64_t)channels * (uint64_t)bits / 8, 2);
    put_le(o, (uint64_t)bits, 2);
    put(o, "data", 4);
    put_le(o, data_bytes, 4);
}

static const char *write_bytes(const char *name, const bytes *o)
{
    static char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *fp = fopen(path, "wb");
    assert_non_null(fp);
    if (o->n)
        assert_int_equal(fwrite(o->b, 1, o->n, fp), o->n);
    assert_int_equal(fclose(fp), 0);
    return path;
}

/* A high-entropy integer sample of channel c, frame k, in [-2^(bits-1), 2^(bits-1)). */
static int64_t sample_int(size_t k, int c, int bits)
{
    uint64_t x = (uint64_t)(k + 1) * 2654435761ULL + (uint64_t)(c + 1) * 40503ULL;
    x ^= x >> 13;
    x *= 0x9E3779B97F4A7C15ULL;
    x ^= x >> 29;
    uint64_t span = (uint64_t)1 << bits;
    return (int64_t)(x % span) - (int64_t)(span / 2);
}

/* Reads path; fails the test unless it reads. */
static ema_recording *read_ok(const char *path)
{
    ema_recording *r = NULL;
    ema_error err;
    ema_error_clear(&err);
    ema_status st = ema_recording_read(path, 0, &r, &err);
    if (st != EMA_OK)
        print_error("%s: %s\n", path, ema_error_detail(&err));
    assert_int_equal(st, EMA_OK);
    assert_non_null(r);
    return r;
}

/* ---- integer formats --------------------------------------------------------------------- */

/* 16-bit PCM, 3 channels: sample v reads as v / 32768, channel c of frame k at k + c n. */
static void pcm16_values_and_layout(void **state)
{
    (void)state;
    enum { NCH = 3, NF = 1237 };
    bytes o = {0};
    wav_header(&o, 1, NCH, 2048, 16, NCH * NF * 2);
    for (size_t k = 0; k < NF; k++)
        for (int c = 0; c < NCH; c++)
            put_le(&o, (uint64_t)sample_int(k, c, 16), 2);
    ema_recording *r = read_ok(write_bytes("pcm16.wav", &o));
    assert_int_equal(r->n_frames, NF);
    assert_int_equal(r->n_channels, NCH);
    assert_close(r->fs_hz, 2048, 0, 0);
    assert_int_equal(r->bits, 16);
    assert_int_equal(r->is_float, 0);
    for (size_t k = 0; k < NF; k++)
        for (int c = 0; c < NCH; c++)
            assert_close(r->data[k + (size_t)c * NF], (double)sample_int(k, c, 16) / 32768.0, 0,
                         0);
    /* the extremes */
    ema_recording_free(r);
    bytes e = {0};
    wav_header(&e, 1, 1, 8000, 16, 6);
    put_le(&e, 0x8000, 2); /* -32768 */
    put_le(&e, 0x7fff, 2); /* 32767 */
    put_le(&e, 0x0000, 2);
    r = read_ok(write_bytes("pcm16-ext.wav", &e));
    assert_int_equal(r->n_frames, 3);
    assert_close(r->data[0], -1.0, 0, 0);
    assert_close(r->data[1], 32767.0 / 32768.0, 0, 0);
    assert_close(r->data[2], 0.0, 0, 0);
    ema_recording_free(r);
    free(o.b);
    free(e.b);
}

/* 8-bit (unsigned, offset 128), 24-bit and 32-bit PCM: v / 2^(bits-1). */
static void pcm8_24_32_scaling(void **state)
{
    (void)state;
    enum { NCH = 2, NF = 301 };
    static const int widths[] = {8, 24, 32};
    for (int w = 0; w < 3; w++) {
        int bits = widths[w];
        bytes o = {0};
        wav_header(&o, 1, NCH, 44100, bits, (uint32_t)(NCH * NF * bits / 8));
        for (size_t k = 0; k < NF; k++)
            for (int c = 0; c < NCH; c++) {
                int64_t v = sample_int(k, c, bits);
                put_le(&o, bits == 8 ? (uint64_t)(v + 128) : (uint64_t)v, bits / 8);
            }
        char name[32];
        snprintf(name, sizeof name, "pcm%d.wav", bits);
        ema_recording *r = read_ok(write_bytes(name, &o));
        assert_int_equal(r->n_frames, NF);
        assert_int_equal(r->n_channels, NCH);
        assert_int_equal(r->bits, bits);
        assert_int_equal(r->is_float, 0);
        assert_close(r->fs_hz, 44100, 0, 0);
        double full = ldexp(1.0, bits - 1);
        for (size_t k = 0; k < NF; k++)
            for (int c = 0; c < NCH; c++)
                assert_close(r->data[k + (size_t)c * NF], (double)sample_int(k, c, bits) / full,
                             0, 0);
        ema_recording_free(r);
        free(o.b);
    }
}

/* ---- float formats ----------------------------------------------------------------------- */

/* IEEE float and double WAV: values as stored, beyond +-1 too; no bit depth. */
static void float_and_double_as_stored(void **state)
{
    (void)state;
    static const double v[] = {0.0, 2.5, -7.25, 1e-3, -0.123456789, 1234.5, -1.0, 3.0e-8};
    enum { NV = sizeof v / sizeof v[0] };
    for (int dbl = 0; dbl < 2; dbl++) {
        bytes o = {0};
        wav_header(&o, 3, 2, 1000, dbl ? 64 : 32, NV * (dbl ? 8 : 4));
        for (int i = 0; i < NV; i++) {
            uint64_t u;
            if (dbl) {
                memcpy(&u, &v[i], 8);
                put_le(&o, u, 8);
            } else {
                float f = (float)v[i];
                uint32_t u32;
                memcpy(&u32, &f, 4);
                put_le(&o, u32, 4);
            }
        }
        ema_recording *r = read_ok(write_bytes(dbl ? "double.wav" : "float.wav", &o));
        assert_int_equal(r->n_channels, 2);
        assert_int_equal(r->n_frames, NV / 2);
        assert_int_equal(r->is_float, 1);
        assert_int_equal(r->bits, 0);
        for (int i = 0; i < NV; i++) {
            double want = dbl ? v[i] : (double)(float)v[i];
            /* interleaved frame i / 2, channel i % 2 */
            assert_close(r->data[(size_t)(i / 2) + (size_t)(i % 2) * r->n_frames], want, 0, 0);
        }
        ema_recording_free(r);
        free(o.b);
    }
}

/* A NaN or an infinity anywhere is an error naming the channel (1-based) and the frame. */
static void non_finite_samples(void **state)
{
    (void)state;
    enum { NCH = 3, NF = 500 };
    static const struct {
        int ch, frame;
        double v;
        const char *what;
    } cases[] = {{2, 17, NAN, "channel 2, frame 17: NaN sample"},
                 {3, 499, INFINITY, "channel 3, frame 499: infinite sample"},
                 {1, 0, -INFINITY, "channel 1, frame 0: infinite sample"}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        bytes o = {0};
        wav_header(&o, 3, NCH, 1000, 32, NCH * NF * 4);
        for (int k = 0; k < NF; k++)
            for (int c = 1; c <= NCH; c++) {
                float f = (c == cases[i].ch && k == cases[i].frame) ? (float)cases[i].v
                                                                    : (float)(0.001 * k - c);
                uint32_t u;
                memcpy(&u, &f, 4);
                put_le(&o, u, 4);
            }
        ema_recording *r = (ema_recording *)1;
        ema_error err;
        ema_error_clear(&err);
        const char *path = write_bytes("nonfinite.wav", &o);
        assert_int_equal(ema_recording_read(path, 0, &r, &err), EMA_EFORMAT);
        assert_null(r);
        assert_int_equal(err.status, EMA_EFORMAT);
        if (!strstr(err.detail, cases[i].what) || !strstr(err.detail, "nonfinite.wav"))
            fail_msg("detail '%s', expected '%s'", err.detail, cases[i].what);
        free(o.b);
    }
}

/* Float files longer than one read request of the reader (16 Ki samples): every sample widened
 * to the double of the same value, across the requests, whatever its bits (random finite bit
 * patterns: subnormals, -0, the largest floats); and a NaN or an infinity in a later request, in
 * the last samples (the tail of a vector loop) or as a signalling NaN is still found. */
static void long_float_files(void **state)
{
    (void)state;
    enum { NCH = 3, NF = 9001 };
    uint64_t rng = 0x5851F42D4C957F2DULL;
    float *v = malloc(NCH * NF * sizeof *v);
    assert_non_null(v);
    for (size_t i = 0; i < NCH * NF; i++) {
        uint32_t u;
        do {
            u = (uint32_t)(ema_test_rand(&rng) * 4294967296.0);
        } while ((u & 0x7f800000u) == 0x7f800000u);
        if (i % 97 == 3)
            u &= 0x807fffffu; /* subnormal or zero of either sign */
        memcpy(&v[i], &u, 4);
    }
    static const struct {
        int ch, frame;
        uint32_t bits;
        const char *what;
    } cases[] = {{0, 0, 0, NULL},
                 {2, 6000, 0x7fc00000u, "channel 2, frame 6000: NaN sample"},
                 {3, NF - 1, 0x7f800000u, "channel 3, frame 9000: infinite sample"},
                 {1, NF - 2, 0xff800000u, "channel 1, frame 8999: infinite sample"},
                 {2, 5461, 0x7f800001u, "channel 2, frame 5461: NaN sample"}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        bytes o = {0};
        wav_header(&o, 3, NCH, 1000, 32, NCH * NF * 4);
        for (int k = 0; k < NF; k++)
            for (int c = 1; c <= NCH; c++) {
                uint32_t u;
                memcpy(&u, &v[(size_t)k * NCH + (size_t)(c - 1)], 4);
                if (c == cases[i].ch && k == cases[i].frame)
                    u = cases[i].bits;
                put_le(&o, u, 4);
            }
        const char *path = write_bytes("longfloat.wav", &o);
        ema_recording *r = NULL;
        ema_error err;
        ema_error_clear(&err);
        ema_status st = ema_recording_read(path, 0, &r, &err);
        if (!cases[i].what) {
            assert_int_equal(st, EMA_OK);
            assert_int_equal(r->n_frames, NF);
            size_t bad = 0;
            for (size_t k = 0; k < NF; k++)
                for (size_t c = 0; c < NCH; c++) {
                    double want = (double)v[k * NCH + c], got = r->data[k + c * NF];
                    bad += memcmp(&want, &got, sizeof got) != 0;
                }
            assert_int_equal(bad, 0);
            ema_recording_free(r);
        } else {
            assert_int_equal(st, EMA_EFORMAT);
            assert_null(r);
            if (!strstr(err.detail, cases[i].what) || !strstr(err.detail, "longfloat.wav"))
                fail_msg("detail '%s', expected '%s'", err.detail, cases[i].what);
        }
        free(o.b);
    }
    free(v);
}

/* ---- lengths ----------------------------------------------------------------------------- */

/* Longer than the first read buffer (64 Ki samples): read in chunks to the end, every value in
 * place; 1 channel (buffer of 65536 frames) and 5 channels (13107 frames). */
static void long_files_are_read_whole(void **state)
{
    (void)state;
    static const struct {
        int nch;
        size_t nf;
    } sizes[] = {{1, 200003}, {5, 70001}};
    for (int s = 0; s < 2; s++) {
        int nch = sizes[s].nch;
        size_t nf = sizes[s].nf;
        bytes o = {0};
        wav_header(&o, 1, nch, 48000, 16, (uint32_t)((size_t)nch * nf * 2));
        for (size_t k = 0; k < nf; k++)
            for (int c = 0; c < nch; c++)
                put_le(&o, (uint64_t)sample_int(k, c, 16), 2);
        ema_recording *r = read_ok(write_bytes("long.wav", &o));
        assert_int_equal(r->n_frames, nf);
        assert_int_equal(r->n_channels, nch);
        size_t bad = 0;
        for (size_t k = 0; k < nf; k++)
            for (int c = 0; c < nch; c++)
                bad += r->data[k + (size_t)c * nf] != (double)sample_int(k, c, 16) / 32768.0;
        assert_int_equal(bad, 0);
        ema_recording_free(r);
        free(o.b);
    }
}

/* The data chunk declares more than the file holds (a recorder stopped, or a streamed file with
 * 0xFFFFFFFF): the frames actually there are read, and only them; a trailing partial frame is
 * dropped. */
static void declared_length_is_not_trusted(void **state)
{
    (void)state;
    enum { NCH = 2, NF = 1000, PRESENT = 613 };
    static const uint32_t declared[] = {NCH * NF * 2, 0xFFFFFFFFu};
    for (int d = 0; d < 2; d++) {
        bytes o = {0};
        wav_header(&o, 1, NCH, 1000, 16, declared[d]);
        for (size_t k = 0; k < PRESENT; k++)
            for (int c = 0; c < NCH; c++)
                put_le(&o, (uint64_t)sample_int(k, c, 16), 2);
        put_le(&o, 0x1234, 2); /* half a frame */
        ema_recording *r = read_ok(write_bytes("trunc.wav", &o));
        assert_int_equal(r->n_frames, PRESENT);
        for (size_t k = 0; k < PRESENT; k++)
            for (int c = 0; c < NCH; c++)
                assert_close(r->data[k + (size_t)c * PRESENT],
                             (double)sample_int(k, c, 16) / 32768.0, 0, 0);
        ema_recording_free(r);
        free(o.b);
    }
}

/* max_frames is a hard cap: a file of N frames reads with a cap of N + 1, not with N - 1 (nor,
 * as docs/reliability.md notes, with exactly N); 0 means 2^28. */
static void frame_cap(void **state)
{
    (void)state;
    enum { NF = 100000 };
    bytes o = {0};
    wav_header(&o, 1, 1, 1000, 16, NF * 2);
    for (size_t k = 0; k < NF; k++)
        put_le(&o, (uint64_t)sample_int(k, 0, 16), 2);
    const char *path = write_bytes("cap.wav", &o);
    ema_recording *r = NULL;
    ema_error err;
    assert_int_equal(ema_recording_read(path, NF + 1, &r, &err), EMA_OK);
    assert_int_equal(r->n_frames, NF);
    ema_recording_free(r);
    r = (ema_recording *)1;
    assert_int_equal(ema_recording_read(path, NF - 1, &r, &err), EMA_ENOMEM);
    assert_null(r);
    assert_non_null(strstr(err.detail, "more than 99999 frames"));
    assert_int_equal(ema_recording_read(path, 0, &r, &err), EMA_OK);
    assert_int_equal(r->n_frames, NF);
    ema_recording_free(r);
    free(o.b);
}

/* ---- FLAC (libsndfile writes it) --------------------------------------------------------- */

static void flac_values(void **state)
{
    (void)state;
    enum { NCH = 2, NF = 4099 };
    char path[512];
    snprintf(path, sizeof path, "%s/x.flac", dir);
    SF_INFO info;
    memset(&info, 0, sizeof info);
    info.samplerate = 2560;
    info.channels = NCH;
    info.format = SF_FORMAT_FLAC | SF_FORMAT_PCM_16;
    SNDFILE *sf = sf_open(path, SFM_WRITE, &info);
    assert_non_null(sf);
    short *buf = malloc(NCH * NF * sizeof *buf);
    assert_non_null(buf);
    for (size_t k = 0; k < NF; k++)
        for (int c = 0; c < NCH; c++)
            buf[k * NCH + (size_t)c] = (short)sample_int(k, c, 16);
    assert_int_equal(sf_writef_short(sf, buf, NF), NF);
    assert_int_equal(sf_close(sf), 0);
    ema_recording *r = read_ok(path);
    assert_int_equal(r->n_frames, NF);
    assert_int_equal(r->n_channels, NCH);
    assert_int_equal(r->bits, 16);
    assert_close(r->fs_hz, 2560, 0, 0);
    for (size_t k = 0; k < NF; k++)
        for (int c = 0; c < NCH; c++)
            assert_close(r->data[k + (size_t)c * NF], buf[k * NCH + (size_t)c] / 32768.0, 0, 0);
    ema_recording_free(r);
    free(buf);
}

/* ---- broken files ------------------------------------------------------------------------ */

static void expect_error(const char *path, ema_status want, const char *fragment)
{
    ema_recording *r = (ema_recording *)1;
    ema_error err;
    ema_error_clear(&err);
    ema_status st = ema_recording_read(path, 0, &r, &err);
    if (st != want || !strstr(err.detail, fragment) || !strstr(err.detail, path))
        fail_msg("%s: status %d '%s', expected %d with '%s'", path, (int)st, err.detail,
                 (int)want, fragment);
    assert_null(r);
}

static void broken_files(void **state)
{
    (void)state;
    char missing[512];
    snprintf(missing, sizeof missing, "%s/no-such-file.wav", dir);
    expect_error(missing, EMA_EIO, "cannot open");
    bytes empty = {0};
    expect_error(write_bytes("empty.wav", &empty), EMA_EFORMAT, "not a readable sound file");
    bytes text = {0};
    put(&text, "RIFF this is not a sound file\n", 30);
    expect_error(write_bytes("text.wav", &text), EMA_EFORMAT, "not a readable sound file");
    /* a header and no sample */
    bytes hdr = {0};
    wav_header(&hdr, 1, 2, 1000, 16, 0);
    expect_error(write_bytes("header-only.wav", &hdr), EMA_EFORMAT, "no samples");
    /* the header cut inside the fmt chunk */
    bytes cut = {0};
    wav_header(&cut, 1, 2, 1000, 16, 400);
    cut.n = 30;
    expect_error(write_bytes("cut.wav", &cut), EMA_EFORMAT, "not a readable sound file");
    /* channel counts: none, more than libsndfile (and ema) read */
    bytes z = {0};
    wav_header(&z, 1, 0, 1000, 16, 400);
    for (int i = 0; i < 200; i++)
        put_le(&z, 0x0101, 2);
    expect_error(write_bytes("zero-channels.wav", &z), EMA_EFORMAT, "not a readable sound file");
    bytes many = {0};
    wav_header(&many, 1, 1025, 1000, 16, 1025 * 2 * 4);
    for (int i = 0; i < 1025 * 4; i++)
        put_le(&many, 0x0101, 2);
    expect_error(write_bytes("1025-channels.wav", &many), EMA_EFORMAT,
                 "not a readable sound file");
    /* 1024 channels claimed over 1600 bytes of data: not one whole frame */
    bytes claim = {0};
    wav_header(&claim, 1, 1024, 1000, 16, 1600);
    for (int i = 0; i < 800; i++)
        put_le(&claim, 0x0101, 2);
    expect_error(write_bytes("1024-channels.wav", &claim), EMA_EFORMAT, "no samples");
    free(empty.b), free(text.b), free(hdr.b), free(cut.b), free(z.b), free(many.b), free(claim.b);
    ema_recording_free(NULL);
}

/* ---- memory images ------------------------------------------------------------------------ */

/* The same bytes from memory give the same recording; errors carry the given name. */
static void memory_reader(void **state)
{
    (void)state;
    enum { NCH = 4, NF = 20000 };
    bytes o = {0};
    wav_header(&o, 1, NCH, 3000, 24, NCH * NF * 3);
    for (size_t k = 0; k < NF; k++)
        for (int c = 0; c < NCH; c++)
            put_le(&o, (uint64_t)sample_int(k, c, 24), 3);
    ema_recording *r = NULL;
    ema_error err;
    assert_int_equal(ema_recording_read_memory(o.b, o.n, "image", 0, &r, &err), EMA_OK);
    assert_int_equal(r->n_frames, NF);
    assert_int_equal(r->n_channels, NCH);
    assert_int_equal(r->bits, 24);
    assert_close(r->fs_hz, 3000, 0, 0);
    for (size_t k = 0; k < NF; k++)
        for (int c = 0; c < NCH; c++)
            assert_close(r->data[k + (size_t)c * NF], sample_int(k, c, 24) / 8388608.0, 0, 0);
    ema_recording *f = read_ok(write_bytes("mem.wav", &o));
    assert_memory_equal(f->data, r->data, NF * NCH * sizeof *r->data);
    ema_recording_free(f);
    ema_recording_free(r);
    /* truncated image: the whole frames present */
    r = NULL;
    size_t keep = 44 + 3 * NCH * 777 + 5;
    assert_int_equal(ema_recording_read_memory(o.b, keep, "image", 0, &r, &err), EMA_OK);
    assert_int_equal(r->n_frames, 777);
    assert_close(r->data[776 + 3 * 777], sample_int(776, 3, 24) / 8388608.0, 0, 0);
    ema_recording_free(r);
    /* errors name the image */
    r = (ema_recording *)1;
    assert_int_equal(ema_recording_read_memory(o.b, 20, "image-20", 0, &r, &err), EMA_EFORMAT);
    assert_null(r);
    assert_non_null(strstr(err.detail, "image-20: not a readable sound file"));
    r = (ema_recording *)1;
    assert_int_equal(ema_recording_read_memory(o.b, 44, "image-44", 0, &r, &err), EMA_EFORMAT);
    assert_null(r);
    assert_non_null(strstr(err.detail, "image-44: no samples"));
    free(o.b);
}

/* Reading leaves the file as it was (content and modification time). */
static void input_is_not_modified(void **state)
{
    (void)state;
    bytes o = {0};
    wav_header(&o, 1, 2, 1000, 16, 2 * 2 * 100);
    for (size_t k = 0; k < 200; k++)
        put_le(&o, (uint64_t)sample_int(k, 0, 16), 2);
    const char *path = write_bytes("keep.wav", &o);
    struct stat before, after;
    assert_int_equal(stat(path, &before), 0);
    ema_recording_free(read_ok(path));
    assert_int_equal(stat(path, &after), 0);
    assert_int_equal(before.st_size, after.st_size);
    assert_true(before.st_mtim.tv_sec == after.st_mtim.tv_sec &&
                before.st_mtim.tv_nsec == after.st_mtim.tv_nsec);
    FILE *fp = fopen(path, "rb");
    assert_non_null(fp);
    unsigned char *back = malloc(o.n);
    assert_non_null(back);
    assert_int_equal(fread(back, 1, o.n, fp), o.n);
    fclose(fp);
    assert_memory_equal(back, o.b, o.n);
    free(back);
    free(o.b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(pcm16_values_and_layout),
        cmocka_unit_test(pcm8_24_32_scaling),
        cmocka_unit_test(float_and_double_as_stored),
        cmocka_unit_test(non_finite_samples),
        cmocka_unit_test(long_float_files),
        cmocka_unit_test(long_files_are_read_whole),
        cmocka_unit_test(declared_length_is_not_trusted),
        cmocka_unit_test(frame_cap),
        cmocka_unit_test(flac_values),
        cmocka_unit_test(broken_files),
        cmocka_unit_test(memory_reader),
        cmocka_unit_test(input_is_not_modified),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
