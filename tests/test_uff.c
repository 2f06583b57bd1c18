/* Universal File Format: every fixture of tests/data/uff-fixtures read (or rejected) with its
 * content checked against the raw text read another way, 58b in both byte orders and widths from
 * bytes packed here, malformed input rejected with file/dataset/line, and FRF and mode sets
 * round-tripped through the writer. */
#include <complex.h>
#include <float.h>
#include <string.h>
#include <unistd.h>
#include "ema_test.h"
#include "ema.h"
#include "ema/uff.h"
#include "internal.h"

/* ---- helpers -------------------------------------------------------------------------------- */

static const char *fixture(char *buf, size_t cap, const char *name)
{
    char rel[256];
    snprintf(rel, sizeof rel, "uff-fixtures/%s", name);
    return ema_test_data(buf, cap, rel);
}

static ema_uff_file *read_ok(const char *path)
{
    ema_uff_file *f = NULL;
    ema_error err;
    ema_error_clear(&err);
    ema_status st = ema_uff_read(path, &f, &err);
    if (st != EMA_OK)
        print_error("%s: %s\n", path, err.detail);
    assert_int_equal(st, EMA_OK);
    assert_non_null(f);
    return f;
}

/* Independent reading of a data block: from line first_line (1-based) on, every blank-separated
 * token up to a line that is just "-1", parsed with strtod. Returns the count. */
static size_t raw_numbers(const char *path, size_t first_line, double *out, size_t cap)
{
    FILE *fp = fopen(path, "rb");
    assert_non_null(fp);
    char line[512];
    size_t ln = 0, n = 0;
    while (fgets(line, sizeof line, fp)) {
        if (++ln < first_line)
            continue;
        char *s = line, *end;
        while (*s == ' ')
            s++;
        if (strncmp(s, "-1", 2) == 0 && (s[2] == '\n' || s[2] == '\r' || s[2] == ' ' || !s[2]))
            break;
        for (;;) {
            double v = strtod(s, &end);
            if (end == s)
                break;
            if (n < cap)
                out[n] = v;
            n++;
            s = end;
        }
    }
    fclose(fp);
    return n;
}

static void write_bytes(const char *path, const void *data, size_t n)
{
    FILE *fp = fopen(path, "wb");
    assert_non_null(fp);
    assert_int_equal(fwrite(data, 1, n, fp), n);
    assert_int_equal(fclose(fp), 0);
}

static unsigned char *load(const char *path, size_t *n)
{
    FILE *fp = fopen(path, "rb");
    assert_non_null(fp);
    fseek(fp, 0, SEEK_END);
    long sz = ftell(fp);
    fseek(fp, 0, SEEK_SET);
    unsigned char *b = malloc((size_t)sz + 1);
    assert_non_null(b);
    assert_int_equal(fread(b, 1, (size_t)sz, fp), (size_t)sz);
    fclose(fp);
    *n = (size_t)sz;
    return b;
}

/* Parse text in memory and expect a format error whose detail holds every given piece. */
static void expect_format_error(const char *name, const char *text, size_t len, ema_status want,
                                const char *const *pieces)
{
    ema_uff_file *f = NULL;
    ema_error err;
    ema_error_clear(&err);
    ema_status st = ema_uff_parse(name, text, len, &f, &err);
    if (st != want)
        print_error("%s: status %d (%s), expected %d\n", name, st, err.detail, want);
    assert_int_equal(st, want);
    assert_null(f);
    for (const char *const *p = pieces; *p; p++) {
        if (!strstr(err.detail, *p))
            print_error("detail '%s' lacks '%s'\n", err.detail, *p);
        assert_non_null(strstr(err.detail, *p));
    }
}

/* Packers for 58b values built in the tests, independent of the library. */
static void pack_f64(unsigned char *b, double v, int big)
{
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    for (int i = 0; i < 8; i++)
        b[big ? 7 - i : i] = (unsigned char)(u >> (8 * i));
}

static void pack_f32(unsigned char *b, float v, int big)
{
    uint32_t u;
    memcpy(&u, &v, sizeof u);
    for (int i = 0; i < 4; i++)
        b[big ? 3 - i : i] = (unsigned char)(u >> (8 * i));
}

/* The eleven ASCII header lines of a 58b (or 58) dataset, written by hand. */
static size_t header_58(char *buf, size_t cap, int binary, int big, size_t nbytes, int fn,
                        int ord, size_t n, int even, double x0, double dx, const char *units)
{
    size_t k = 0;
    k += (size_t)snprintf(buf + k, cap - k, "    -1\n");
    if (binary)
        k += (size_t)snprintf(buf + k, cap - k, "    58b%6d%6d%12d%12zu%6d%6d%12d%12d\n",
                              big ? 2 : 1, 2, 11, nbytes, 0, 0, 0, 0);
    else
        k += (size_t)snprintf(buf + k, cap - k, "    58\n");
    k += (size_t)snprintf(buf + k, cap - k, "packed by the test\nNONE\nNONE\nNONE\nNONE\n");
    k += (size_t)snprintf(buf + k, cap - k,
                          "%5d%10d%5d%10d %-10s%10d%4d %-10s%10d%4d\n", fn, 1, 0, 0, "NONE", 7,
                          3, "NONE", 2, -3);
    k += (size_t)snprintf(buf + k, cap - k, "%10d%10zu%10d%13.5E%13.5E%13.5E\n", ord, n, even,
                          x0, dx, 0.0);
    k += (size_t)snprintf(buf + k, cap - k, "%10d%5d%5d%5d %-20s %-20s\n", 18, 0, 0, 0,
                          "Frequency", "Hz");
    k += (size_t)snprintf(buf + k, cap - k, "%10d%5d%5d%5d %-20s %-20s\n", 12, 1, 0, 0,
                          "Acceleration", units);
    k += (size_t)snprintf(buf + k, cap - k, "%10d%5d%5d%5d %-20s %-20s\n", 13, 0, 1, 0, "Force",
                          "N");
    k += (size_t)snprintf(buf + k, cap - k, "%10d%5d%5d%5d %-20s %-20s\n", 0, 0, 0, 0, "NONE",
                          "NONE");
    return k;
}

/* ---- fixtures written by other tools --------------------------------------------------------- */

static void fixture_ascii_time_data(void **state)
{
    (void)state;
    char path[1024];
    fixture(path, sizeof path, "Sample_UFF58_ascii.uff");
    ema_uff_file *f = read_ok(path);
    assert_int_equal(f->n_58, 1);
    const ema_uff_58 *r = &f->d58[0];
    assert_int_equal(r->function_type, EMA_UFF_FN_TIME);
    assert_int_equal(r->ordinate_type, EMA_UFF_REAL_SINGLE);
    assert_int_equal(r->even, 1);
    assert_int_equal(r->binary, 0);
    assert_int_equal(r->n, 79292);
    assert_close(r->dx, 1.52588e-05, 0, 0);
    assert_string_equal(r->id[0], "Mic 01.0Scalar");
    assert_string_equal(r->resp_entity, "Mic 01");
    assert_int_equal(r->resp_dir, 1);
    assert_string_equal(r->axis[0].units, "s");
    assert_string_equal(r->axis[1].units, "Pa");
    assert_int_equal(r->axis[1].data_type, 21);
    assert_null(r->x);
    /* every value against a blank-separated strtod reading of the same text */
    double *raw = malloc(90000 * sizeof *raw);
    assert_non_null(raw);
    size_t n = raw_numbers(path, 14, raw, 90000);
    assert_int_equal(n, 79292);
    for (size_t i = 0; i < n; i++)
        if (r->y[i] != raw[i])
            assert_close(r->y[i], raw[i], 0, 0);
    assert_close(r->y[0], -1.47553E-02, 0, 0);
    assert_close(r->y[79291], -4.31469E-03, 0, 0);
    free(raw);
    assert_int_equal(f->n_55 + f->n_nodes + f->n_skipped, 0);
    ema_uff_file_free(f);
}

static void fixture_binary_single_matches_ascii(void **state)
{
    (void)state;
    char pa[1024], pb[1024];
    ema_uff_file *fa = read_ok(fixture(pa, sizeof pa, "Sample_UFF58_ascii.uff"));
    ema_uff_file *fb = read_ok(fixture(pb, sizeof pb, "Sample_UFF58b_bin.uff"));
    assert_int_equal(fb->n_58, 1);
    const ema_uff_58 *a = &fa->d58[0], *b = &fb->d58[0];
    assert_int_equal(b->binary, 1);
    assert_int_equal(b->big_endian, 0);
    assert_int_equal(b->ordinate_type, EMA_UFF_REAL_SINGLE);
    assert_int_equal(b->n, a->n);
    assert_string_equal(b->id[2], "18-Apr-16 13:49:58");
    assert_string_equal(b->axis[1].units, "Pa");
    /* the same microphone record: the ASCII copy is printed to 6 significant digits */
    for (size_t i = 0; i < a->n; i++)
        if (fabs(b->y[i] - a->y[i]) > 5.01e-6 * fabs(b->y[i]) + 1e-30)
            assert_close(b->y[i], a->y[i], 5.01e-6, 1e-30);
    /* and the first and last value straight from the bytes */
    size_t len;
    unsigned char *raw = load(pb, &len);
    size_t hdr = 0;
    for (int lines = 0; lines < 13; hdr++)
        if (raw[hdr] == '\n')
            lines++;
    assert_int_equal(len - hdr, 79292 * 4 + strlen("    -1\r\n"));
    float v0, vl;
    unsigned char t[4];
    for (int i = 0; i < 4; i++)
        t[i] = raw[hdr + i];
    uint32_t u = (uint32_t)t[0] | (uint32_t)t[1] << 8 | (uint32_t)t[2] << 16 | (uint32_t)t[3] << 24;
    memcpy(&v0, &u, 4);
    size_t last = hdr + 79291 * 4;
    u = (uint32_t)raw[last] | (uint32_t)raw[last + 1] << 8 | (uint32_t)raw[last + 2] << 16 |
        (uint32_t)raw[last + 3] << 24;
    memcpy(&vl, &u, 4);
    assert_true(b->y[0] == (double)v0);
    assert_true(b->y[79291] == (double)vl);
    free(raw);
    ema_uff_file_free(fa);
    ema_uff_file_free(fb);
}

static void fixture_binary_double_sine(void **state)
{
    (void)state;
    char path[1024];
    ema_uff_file *f = read_ok(fixture(path, sizeof path, "binary8byte.uff"));
    assert_int_equal(f->n_58, 1);
    const ema_uff_58 *r = &f->d58[0];
    assert_int_equal(r->ordinate_type, EMA_UFF_REAL_DOUBLE);
    assert_int_equal(r->n, 250);
    assert_close(r->dx, 0.01, 0, 0);
    assert_string_equal(r->axis[1].units, "g");
    assert_string_equal(r->resp_entity, "sine 5 Hz");
    assert_int_equal(r->resp_node, 1);
    /* a 5 Hz unit sine sampled at 100 Hz (computed by its writer in single precision, so the
     * phase error grows along the record to 7.4e-6 at the end) */
    for (size_t k = 0; k < r->n; k++)
        assert_close(r->y[k], sin(2 * M_PI * 5.0 * (double)k * 0.01), 0, 1e-5);
    ema_uff_file_free(f);
}

static void fixture_frf_with_non_ascii_unit(void **state)
{
    (void)state;
    char path[1024];
    fixture(path, sizeof path, "non_ascii_header.uff");
    ema_uff_file *f = read_ok(path);
    assert_int_equal(f->n_58, 1);
    const ema_uff_58 *r = &f->d58[0];
    assert_int_equal(r->function_type, EMA_UFF_FN_FRF);
    assert_int_equal(r->ordinate_type, EMA_UFF_COMPLEX_SINGLE);
    assert_int_equal(r->n, 6);
    assert_string_equal(r->id[4], "H1 : #  2 / #  1");
    assert_string_equal(r->axis[1].units, "(1/N)*(m/s\xb2)");
    double raw[16];
    assert_int_equal(raw_numbers(path, 14, raw, 16), 12);
    for (int i = 0; i < 12; i++)
        assert_close(r->y[i], raw[i], 0, 0);
    ema_uff_file_free(f);

    ema_frf_set *s = NULL;
    ema_error err;
    assert_int_equal(ema_uff_read_frf_set(path, &s, &err), EMA_OK);
    assert_int_equal(s->n_freq, 6);
    assert_int_equal(s->n_frf, 1);
    assert_close(s->df_hz, 1.95313e-01, 0, 0);
    assert_close(s->f0_hz, 0, 0, 0);
    assert_int_equal(s->type, EMA_FRF_ACCELERANCE); /* "m/s" followed by a squared sign */
    assert_null(s->coherence);
    assert_close(creal(s->h[0]), 0.407994, 0, 0);
    assert_close(creal(s->h[5]), 3.75037, 0, 0);
    assert_close(cimag(s->h[5]), 2.93363, 0, 0);
    assert_close(s->exp_window_tau_s, 0, 0, 0);
    ema_frf_set_free(s);
}

static void fixture_psd_uneven(void **state)
{
    (void)state;
    char path[1024];
    fixture(path, sizeof path, "sample_dataset58_psd.uff");
    ema_uff_file *f = read_ok(path);
    assert_int_equal(f->n_58, 1);
    const ema_uff_58 *r = &f->d58[0];
    assert_int_equal(r->function_type, EMA_UFF_FN_PSD);
    assert_int_equal(r->ordinate_type, EMA_UFF_COMPLEX_SINGLE);
    assert_int_equal(r->even, 0);
    assert_int_equal(r->n, 3201);
    assert_non_null(r->x);
    assert_string_equal(r->id[0], "Power Spectral Density (PSD)");
    double *raw = malloc(10000 * sizeof *raw);
    assert_non_null(raw);
    assert_int_equal(raw_numbers(path, 14, raw, 10000), 3 * 3201);
    for (size_t k = 0; k < r->n; k++) {
        assert_close(r->x[k], (double)k, 0, 0); /* 1 Hz lines from 0 to 3200 Hz */
        assert_close(r->x[k], raw[3 * k], 0, 0);
        assert_close(r->y[2 * k], raw[3 * k + 1], 0, 0);
        assert_close(r->y[2 * k + 1], raw[3 * k + 2], 0, 0);
    }
    assert_close(r->y[2 * 3200], 2.634827E-10, 0, 0);
    free(raw);
    ema_uff_file_free(f);
    /* no FRF in it */
    ema_frf_set *s = NULL;
    ema_error err;
    assert_int_equal(ema_uff_read_frf_set(path, &s, &err), EMA_ENODATA);
    assert_non_null(strstr(err.detail, "sample_dataset58_psd.uff"));
    assert_null(s);
}

static void fixture_short_last_line(void **state)
{
    (void)state;
    char path[1024];
    fixture(path, sizeof path, "time-history-not-all-columns-filled.uff");
    ema_uff_file *f = read_ok(path);
    assert_int_equal(f->n_58, 1);
    const ema_uff_58 *r = &f->d58[0];
    assert_int_equal(r->n, 13);
    assert_close(r->dx, 5e-5, 0, 0); /* written with a 3-digit exponent */
    assert_string_equal(r->axis[1].units, "m/s\xc2\xb2");
    assert_string_equal(r->id[1], "UFF58 file created by HBM catman");
    double raw[16];
    assert_int_equal(raw_numbers(path, 14, raw, 16), 13);
    for (int i = 0; i < 13; i++)
        assert_close(r->y[i], raw[i], 0, 0);
    assert_close(r->y[12], -5.84096, 0, 0);
    ema_uff_file_free(f);
}

static void fixture_truncated_record_rejected(void **state)
{
    (void)state;
    char path[1024];
    fixture(path, sizeof path, "dataset_milestone_in_header.uff");
    /* the header declares 2508876 samples, the file holds 42 */
    double raw[64];
    assert_int_equal(raw_numbers(path, 14, raw, 64), 42);
    ema_uff_file *f = NULL;
    ema_error err;
    assert_int_equal(ema_uff_read(path, &f, &err), EMA_EFORMAT);
    assert_null(f);
    assert_non_null(strstr(err.detail, "dataset_milestone_in_header.uff: dataset 58 #1, line 9:"));
    assert_non_null(strstr(err.detail, "2508876"));
}

static void fixture_modes_translation(void **state)
{
    (void)state;
    char path[1024];
    ema_uff_file *f = read_ok(fixture(path, sizeof path, "uff55_translation.uff"));
    assert_int_equal(f->n_55, 3);
    static const double freq[3] = {10.0, 12.0, 13.0};
    for (int m = 0; m < 3; m++) {
        const ema_uff_55 *d = &f->d55[m];
        assert_int_equal(d->analysis_type, 2);
        assert_int_equal(d->data_type, 2);
        assert_int_equal(d->n_per_node, 3);
        assert_int_equal(d->mode_number, m + 1);
        assert_close(d->frequency_hz, freq[m], 0, 0);
        assert_int_equal(d->n_nodes, 4);
        for (int i = 0; i < 4; i++)
            assert_int_equal(d->node[i], i + 1);
    }
    /* values read by hand from the text */
    assert_close(f->d55[0].values[0], -1.46518, 0, 0);
    assert_close(f->d55[0].values[11], 7.24863e-01, 0, 0);
    assert_close(f->d55[1].values[0], 1.82904, 0, 0);
    assert_int_equal(f->n_58, 0);
    ema_uff_file_free(f);
    ema_frf_set *s = NULL;
    ema_error err;
    assert_int_equal(ema_uff_read_frf_set(path, &s, &err), EMA_ENODATA);
    ema_mode_set *ms = NULL;
    assert_int_equal(ema_uff_read_modes(path, &ms, &err), EMA_OK);
    assert_int_equal(ms->n_modes, 3);
    assert_int_equal(ms->n_dof, 12);
    assert_int_equal(ms->dof_node[11], 4);
    assert_int_equal(ms->dof_dir[11], 3);
    assert_close(ms->modes[2].frequency_hz, 13.0, 0, 0);
    assert_close(ms->modes[2].damping_ratio, 0.0, 0, 0);
    assert_close(creal(ms->modes[0].shape[11]), 7.24863e-01, 0, 0);
    ema_mode_set_free(ms);
    char other[1024];
    assert_int_equal(ema_uff_read_modes(fixture(other, sizeof other, "binary8byte.uff"), &ms,
                                        &err), EMA_ENODATA);
    assert_null(ms);
}

static void fixture_modes_rotation(void **state)
{
    (void)state;
    char path[1024];
    fixture(path, sizeof path, "uff55_translation_rotation.uff");
    ema_uff_file *f = read_ok(path);
    assert_int_equal(f->n_55, 1);
    const ema_uff_55 *d = &f->d55[0];
    assert_int_equal(d->n_per_node, 6);
    assert_int_equal(d->data_characteristic, 3);
    assert_close(d->frequency_hz, 97.013, 0, 0);
    /* nodes and values counted independently: from line 11, a node line then 6 numbers */
    double *raw = malloc(4096 * sizeof *raw);
    assert_non_null(raw);
    size_t n = raw_numbers(path, 11, raw, 4096);
    assert_int_equal(n % 7, 0);
    assert_int_equal(d->n_nodes, n / 7);
    for (size_t i = 0; i < d->n_nodes; i++) {
        assert_int_equal(d->node[i], (int)raw[7 * i]);
        for (int j = 0; j < 6; j++)
            assert_close(d->values[6 * i + (size_t)j], raw[7 * i + 1 + (size_t)j], 0, 0);
    }
    free(raw);
    ema_uff_file_free(f);
}

static void fixture_nodes_and_skipped(void **state)
{
    (void)state;
    char path[1024];
    ema_uff_file *f = read_ok(fixture(path, sizeof path, "heat_engine_housing.uff"));
    assert_int_equal(f->n_nodes, 10);
    for (int i = 0; i < 10; i++) {
        assert_int_equal(f->nodes[i].label, i + 1);
        assert_int_equal(f->nodes[i].dataset, 2411);
        assert_int_equal(f->nodes[i].color, 11);
    }
    assert_close(f->nodes[0].xyz[0], -1.711755676269531E+02, 0, 0);
    assert_close(f->nodes[0].xyz[1], 1.036403427124023E+02, 0, 0);
    assert_close(f->nodes[0].xyz[2], 1.384829101562500E+02, 0, 0);
    assert_close(f->nodes[9].xyz[1], 1.019969635009766E+02, 0, 0);
    assert_int_equal(f->n_skipped, 4);
    static const int ds[4] = {151, 164, 2412, 2414};
    static const size_t line[4] = {2, 12, 41, 60};
    for (int i = 0; i < 4; i++) {
        assert_int_equal(f->skipped[i].dataset, ds[i]);
        assert_int_equal(f->skipped[i].line, line[i]);
        assert_non_null(strstr(f->skipped[i].text, "not read"));
    }
    assert_int_equal(f->n_58 + f->n_55, 0);
    ema_uff_file_free(f);
}

/* ---- 58b packed here ------------------------------------------------------------------------ */

static void binary_big_endian_double_complex(void **state)
{
    (void)state;
    enum { N = 37 };
    char dir[256], path[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/be.uff", dir);
    static unsigned char buf[4096];
    size_t k = header_58((char *)buf, sizeof buf, 1, 1, N * 16, 4, 6, N, 1, 2.5, 0.25, "m/s^2");
    double want_re[N], want_im[N];
    for (int i = 0; i < N; i++) {
        want_re[i] = 1.0 / (1.0 + i) - 0.0371 * i;
        want_im[i] = -2.385e-3 * i * i;
        pack_f64(buf + k, want_re[i], 1);
        pack_f64(buf + k + 8, want_im[i], 1);
        k += 16;
    }
    k += (size_t)snprintf((char *)buf + k, sizeof buf - k, "    -1\n");
    write_bytes(path, buf, k);
    ema_frf_set *s = NULL;
    ema_error err;
    assert_int_equal(ema_uff_read_frf_set(path, &s, &err), EMA_OK);
    assert_int_equal(s->n_freq, N);
    assert_int_equal(s->n_frf, 1);
    assert_close(s->f0_hz, 2.5, 0, 0);
    assert_close(s->df_hz, 0.25, 0, 0);
    assert_int_equal(s->resp_node[0], 7);
    assert_int_equal(s->resp_dir[0], 3);
    assert_int_equal(s->ref_node[0], 2);
    assert_int_equal(s->ref_dir[0], -3);
    for (int i = 0; i < N; i++) {
        assert_true(creal(s->h[i]) == want_re[i]);
        assert_true(cimag(s->h[i]) == want_im[i]);
    }
    ema_frf_set_free(s);
    remove(path);
    remove(dir);
}

/* A 58b whose header counts 8 bytes per value whatever the type (pyuff writes num_pts x 8 for
 * complex doubles and uneven pairs, then '    -1' right after the values, and reads by record
 * 7): read by record 7, exactly, with one warning for the file. */
static void binary_byte_count_of_other_writers(void **state)
{
    (void)state;
    enum { N = 19 };
    static unsigned char buf[8192];
    size_t k = 0;
    double want[2][2 * N];
    for (int d = 0; d < 2; d++) {
        k += header_58((char *)buf + k, sizeof buf - k, 1, 0, N * 8, 4, 6, N, 1, 4.0, 0.5, "g");
        for (int i = 0; i < 2 * N; i++) {
            want[d][i] = (d + 1) * (0.731 * i - 2.385) / (1.0 + i * i);
            pack_f64(buf + k, want[d][i], 0);
            k += 8;
        }
        k += (size_t)snprintf((char *)buf + k, sizeof buf - k, "    -1\n");
    }
    /* an uneven real function: N (x, y) pairs, 16 N bytes, counted as 8 N */
    k += header_58((char *)buf + k, sizeof buf - k, 1, 0, N * 8, 1, 4, N, 0, 0, 0, "g");
    for (int i = 0; i < N; i++, k += 16) {
        pack_f64(buf + k, 1.5 * i * i, 0);
        pack_f64(buf + k + 8, -0.25 * i, 0);
    }
    k += (size_t)snprintf((char *)buf + k, sizeof buf - k, "    -1\n");
    ema_uff_file *f = NULL;
    ema_error err;
    assert_int_equal(ema_uff_parse("pyuff.uff", buf, k, &f, &err), EMA_OK);
    assert_int_equal(f->n_58, 3);
    assert_int_equal(f->n_warnings, 3);
    assert_non_null(strstr(f->warning, "dataset 58 #1, line 2:"));
    assert_non_null(strstr(f->warning, "declares 152 bytes"));
    assert_non_null(strstr(f->warning, "needs 304"));
    for (int d = 0; d < 2; d++) {
        assert_int_equal(f->d58[d].n, N);
        for (int i = 0; i < 2 * N; i++)
            assert_true(f->d58[d].y[i] == want[d][i]);
    }
    assert_int_equal(f->d58[2].n, N);
    for (int i = 0; i < N; i++) {
        assert_true(f->d58[2].x[i] == 1.5 * i * i);
        assert_true(f->d58[2].y[i] == -0.25 * i);
    }
    /* the FRF set says it once, with the count */
    ema_frf_set *s = NULL;
    assert_int_equal(ema_uff_frf_set_from_file("pyuff.uff", f, &s, &err), EMA_OK);
    assert_int_equal(s->n_frf, 2);
    assert_non_null(strstr(s->warning, "declares 152 bytes"));
    assert_non_null(strstr(s->warning, "and 2 more datasets alike"));
    ema_frf_set_free(s);
    ema_uff_file_free(f);
    /* a file the reader takes as it is carries no warning */
    k = header_58((char *)buf, sizeof buf, 1, 0, N * 16, 4, 6, N, 1, 4.0, 0.5, "g");
    memset(buf + k, 0, N * 16);
    k += N * 16;
    k += (size_t)snprintf((char *)buf + k, sizeof buf - k, "    -1\n");
    assert_int_equal(ema_uff_parse("plain.uff", buf, k, &f, &err), EMA_OK);
    assert_int_equal(f->n_warnings, 0);
    assert_string_equal(f->warning, "");
    ema_uff_file_free(f);
}

static void binary_single_both_orders(void **state)
{
    (void)state;
    enum { N = 23 };
    for (int big = 0; big < 2; big++) {
        /* uneven real single: (x, y) pairs */
        static unsigned char buf[4096];
        size_t k = header_58((char *)buf, sizeof buf, 1, big, N * 8, 1, 2, N, 0, 0, 0, "m/s^2");
        float x[N], y[N];
        for (int i = 0; i < N; i++) {
            x[i] = (float)(0.1 * i * i);
            y[i] = (float)(3.3e-4 * (i - 11) * (big ? -1 : 1));
            pack_f32(buf + k, x[i], big);
            pack_f32(buf + k + 4, y[i], big);
            k += 8;
        }
        /* CRLF closing line as some writers put it */
        k += (size_t)snprintf((char *)buf + k, sizeof buf - k, "    -1\r\n");
        /* a second dataset: even complex single */
        k += header_58((char *)buf + k, sizeof buf - k, 1, big, N * 8, 4, 5, N, 1, 0, 2, "g");
        for (int i = 0; i < N; i++) {
            pack_f32(buf + k, (float)i, big);
            pack_f32(buf + k + 4, -(float)i / 7.0f, big);
            k += 8;
        }
        k += (size_t)snprintf((char *)buf + k, sizeof buf - k, "    -1\n");
        ema_uff_file *f = NULL;
        ema_error err;
        assert_int_equal(ema_uff_parse("packed.uff", buf, k, &f, &err), EMA_OK);
        assert_int_equal(f->n_58, 2);
        assert_int_equal(f->d58[0].big_endian, big);
        assert_int_equal(f->d58[0].even, 0);
        for (int i = 0; i < N; i++) {
            assert_true(f->d58[0].x[i] == (double)x[i]);
            assert_true(f->d58[0].y[i] == (double)y[i]);
            assert_true(f->d58[1].y[2 * i] == (double)(float)i);
            assert_true(f->d58[1].y[2 * i + 1] == (double)(-(float)i / 7.0f));
        }
        ema_uff_file_free(f);
    }
}

/* ---- quirks accepted ------------------------------------------------------------------------ */

static void ascii_quirks(void **state)
{
    (void)state;
    /* D exponents, a bare-sign exponent, CRLF and LF mixed, fields without blanks between them,
     * a short last line, Latin-1 and UTF-8 bytes in the ID lines, blank lines between datasets */
    static const char text[] =
        "    -1\r\n"
        "    58\n"
        "caf\xe9 \xc2\xb5m test\r\n"
        "NONE\n"
        "NONE\r\n"
        "NONE\n"
        "NONE\n"
        "    4         0    0         0 NONE              12   3 NONE               1   3\r\n"
        "         6         3         1  1.00000D+01  5.00000D-01  0.00000E+00\n"
        "        18    0    0    0 Frequency            Hz\n"
        "        12    1    0    0 Acceleration         m/s^2\r\n"
        "        13    0    1    0 Force                N\n"
        "         0    0    0    0 NONE                 NONE\n"
        "-1.250000000000D+000-2.500000000000E-001 3.000000000000d+002  4.000000000000+003\r\n"
        "  5.000000000000E-01 -6.000000000000E+00\n"
        "    -1\n"
        "\n"
        "    -1\n"
        "    58\n"
        "NONE\nNONE\nNONE\nNONE\nNONE\n"
        "    1         0    0         0 NONE               0   0 NONE               0   0\n"
        "         2         8         1  0.00000E+00  1.00000E-03  0.00000E+00\n"
        "        17    0    0    0 Time                 s\n"
        "         1    0    0    0 NONE                 V\n"
        "         0    0    0    0 NONE                 NONE\n"
        "         0    0    0    0 NONE                 NONE\n"
        "-1.00000E+000-2.00000E+000-3.00000E+000-4.00000E+000-5.00000E+000-6.00000E+000\n"
        " 7.00000E-01 8.0D-1\n"
        "    -1\n";
    ema_uff_file *f = NULL;
    ema_error err;
    if (ema_uff_parse("quirks.uff", text, sizeof text - 1, &f, &err) != EMA_OK)
        print_error("%s\n", err.detail);
    assert_non_null(f);
    assert_int_equal(f->n_58, 2);
    const ema_uff_58 *r = &f->d58[0];
    assert_string_equal(r->id[0], "caf\xe9 \xc2\xb5m test");
    assert_int_equal(r->n, 3);
    assert_close(r->x0, 10.0, 0, 0);
    assert_close(r->dx, 0.5, 0, 0);
    static const double want[6] = {-1.25, -0.25, 300.0, 4000.0, 0.5, -6.0};
    for (int i = 0; i < 6; i++)
        assert_close(r->y[i], want[i], 0, 0);
    const ema_uff_58 *t = &f->d58[1];
    assert_int_equal(t->n, 8);
    for (int i = 0; i < 6; i++)
        assert_close(t->y[i], -(i + 1.0), 0, 0);
    assert_close(t->y[6], 0.7, 0, 0);
    assert_close(t->y[7], 0.8, 0, 0);
    ema_uff_file_free(f);
}

/* ---- malformed input ------------------------------------------------------------------------ */

#define HDR58(ord, n, even)                                                                       \
    "    -1\n    58\nNONE\nNONE\nNONE\nNONE\nNONE\n"                                           \
    "    4         0    0         0 NONE               1   3 NONE               1   3\n"        \
    "         " ord n "         " even "  0.00000E+00  1.00000E+00  0.00000E+00\n" \
    "        18    0    0    0 NONE                 Hz\n"                                      \
    "        12    1    0    0 NONE                 m/s^2\n"                                   \
    "        13    0    1    0 NONE                 N\n"                                       \
    "         0    0    0    0 NONE                 NONE\n"

#define GOOD58 HDR58("2", "         2", "1") "  1.00000E+00  2.00000E+00\n    -1\n"

static void malformed_input_rejected(void **state)
{
    (void)state;
    static const struct {
        const char *name, *text;
        const char *pieces[4];
    } cases[] = {
        {"trunc.uff", GOOD58 HDR58("2", "         4", "1") "  1.00000E+00  2.00000E+00\n",
         {"trunc.uff: dataset 58 #2, line 29:", "file ends in record 12 after 2 of 4", NULL}},
        {"early.uff", GOOD58 HDR58("2", "         4", "1") "  1.00000E+00  2.00000E+00\n    -1\n",
         {"early.uff: dataset 58 #2, line 30:", "record 12 ends after 2 of 4", NULL}},
        {"garbage.uff", HDR58("2", "         3", "1") "  1.00000E+00  2.0000xE+00  3.00000E+00\n    -1\n",
         {"garbage.uff: dataset 58 #1, line 14:", "'2.0000xE+00'", "columns 14-26", NULL}},
        {"range.uff", HDR58("2", "         1", "1") "  1.0000E+999\n    -1\n",
         {"range.uff: dataset 58 #1, line 14:", "out of range", NULL}},
        {"extra.uff", HDR58("2", "         2", "1") "  1.00000E+00  2.00000E+00  3.00000E+00\n    -1\n",
         {"extra.uff: dataset 58 #1, line 14:", "3 values where 2 were declared", NULL}},
        {"extraline.uff", HDR58("2", "         2", "1") "  1.00000E+00  2.00000E+00\n  3.00000E+00\n    -1\n",
         {"extraline.uff: dataset 58 #1, line 15:", "closing the dataset after the 2 declared",
          NULL}},
        {"absurd.uff", HDR58("2", " 999999999", "1") "  1.00000E+00\n    -1\n",
         {"absurd.uff: dataset 58 #1, line 9:", "999999999", NULL}},
        {"ordtype.uff", HDR58("3", "         1", "1") "  1.00000E+00\n    -1\n",
         {"ordtype.uff: dataset 58 #1, line 9:", "ordinate data type 3", NULL}},
        {"header.uff", "    -1\n    58\nNONE\nNONE\n",
         {"header.uff: dataset 58 #1, line 4:", "record 3", NULL}},
        {"rec6.uff", "    -1\n    58\nNONE\nNONE\nNONE\nNONE\nNONE\n    4 xx\n",
         {"rec6.uff: dataset 58 #1, line 8:", "record 6 field 2", NULL}},
        {"notuff.uff", "RIFF....WAVEfmt \n",
         {"notuff.uff: line 1:", "expected '    -1' opening a dataset", NULL}},
        {"node.uff", "    -1\n  2411\n         1         0         0        11\n   1.0   2.0\n",
         {"node.uff: dataset 2411 #1, line 4:", "record 2", NULL}},
        {"mode.uff", "    -1\n    55\nNONE\nNONE\nNONE\nNONE\nNONE\n"
                     "         1         2         2         8         2         3\n"
                     "         2         4         1         1\n"
                     "  1.00000e+01  0.00000e+00  0.00000e+00  0.00000e+00\n"
                     "         1\n  1.0e+00  2.0e+00\n    -1\n",
         {"mode.uff: dataset 55 #1, line 13:", "record 10 ends after 2 of 3", NULL}},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        expect_format_error(cases[i].name, cases[i].text, strlen(cases[i].text), EMA_EFORMAT,
                            cases[i].pieces);
}

static void malformed_binary_rejected(void **state)
{
    (void)state;
    static unsigned char buf[2048];
    /* byte count in the 58b header disagrees with record 7, and the values up to the dataset's
     * end (60 bytes) match neither: the 4 blanks of '    -1' must not pass for values */
    size_t k = header_58((char *)buf, sizeof buf, 1, 0, 7 * 8, 4, 4, 8, 1, 0, 1, "g");
    memset(buf + k, 0, 64);
    k += 60;
    k += (size_t)snprintf((char *)buf + k, sizeof buf - k, "    -1\n");
    const char *p1[] = {"bytes.uff: dataset 58 #1, line 2:", "declares 56 bytes", "needs 64", NULL};
    expect_format_error("bytes.uff", (char *)buf, k, EMA_EFORMAT, p1);
    /* the header's count is right and record 7 wrong: the values end early */
    k = header_58((char *)buf, sizeof buf, 1, 0, 8 * 8, 4, 4, 16, 1, 0, 1, "g");
    memset(buf + k, 0, 64);
    k += 64;
    k += (size_t)snprintf((char *)buf + k, sizeof buf - k, "    -1\n");
    const char *p1b[] = {"rec7.uff: dataset 58 #1, line 2:", "declares 64 bytes", "needs 128", NULL};
    expect_format_error("rec7.uff", (char *)buf, k, EMA_EFORMAT, p1b);
    /* more bytes declared than the file holds */
    k = header_58((char *)buf, sizeof buf, 1, 0, 1000000 * 8, 4, 4, 1000000, 1, 0, 1, "g");
    memset(buf + k, 0, 64);
    k += 64;
    const char *p2[] = {"short.uff: dataset 58 #1, line 13:", "8000000 bytes declared", NULL};
    expect_format_error("short.uff", (char *)buf, k, EMA_EFORMAT, p2);
    /* values present but the closing -1 missing */
    k = header_58((char *)buf, sizeof buf, 1, 0, 8, 4, 4, 1, 1, 0, 1, "g");
    memset(buf + k, 0, 8);
    k += 8;
    k += (size_t)snprintf((char *)buf + k, sizeof buf - k, "  1.0\n");
    const char *p3[] = {"close.uff: dataset 58 #1, line 14:", "closing the dataset", NULL};
    expect_format_error("close.uff", (char *)buf, k, EMA_EFORMAT, p3);
    /* a floating-point format other than IEEE */
    k = (size_t)snprintf((char *)buf, sizeof buf, "    -1\n    58b     1     3          11"
                         "           8     0     0           0           0\n");
    const char *p4[] = {"vax.uff: dataset 58 #1, line 2:", "floating-point format 3", NULL};
    expect_format_error("vax.uff", (char *)buf, k, EMA_EFORMAT, p4);
}

/* Every prefix of a valid file and random byte changes: the parser returns OK or EFORMAT. */
static void truncations_and_corruptions_never_crash(void **state)
{
    (void)state;
    static unsigned char buf[4096];
    size_t k = header_58((char *)buf, sizeof buf, 1, 1, 6 * 16, 4, 6, 6, 1, 0, 1, "m/s^2");
    for (int i = 0; i < 12; i++, k += 8)
        pack_f64(buf + k, 0.5 * i - 1.0, 1);
    k += (size_t)snprintf((char *)buf + k, sizeof buf - k, "    -1\n");
    k += (size_t)snprintf((char *)buf + k, sizeof buf - k, "%s",
                          HDR58("6", "         2", "1") "  1.00000E+00  2.00000E+00  3.00000E+00"
                          "  4.00000E+00\n    -1\n"
                          "    -1\n    15\n         1         0         0         0"
                          "  1.00000E+00  2.00000E+00  3.00000E+00\n    -1\n");
    ema_uff_file *f = NULL;
    assert_int_equal(ema_uff_parse("whole.uff", buf, k, &f, NULL), EMA_OK);
    assert_int_equal(f->n_58, 2);
    assert_int_equal(f->n_nodes, 1);
    ema_uff_file_free(f);
    size_t n_ok = 0;
    for (size_t len = 0; len < k; len++) {
        ema_status st = ema_uff_parse("cut.uff", buf, len, &f, NULL);
        assert_true(st == EMA_OK || st == EMA_EFORMAT);
        if (st == EMA_OK) {
            n_ok++;
            ema_uff_file_free(f);
        }
    }
    assert_true(n_ok >= 2); /* the empty prefix and the cuts after a complete dataset */
    uint64_t rng = 0x5eed1234abcdULL;
    static unsigned char mod[4096];
    for (int trial = 0; trial < 3000; trial++) {
        memcpy(mod, buf, k);
        int changes = 1 + (int)(ema_test_rand(&rng) * 4);
        for (int c = 0; c < changes; c++) {
            size_t at = (size_t)(ema_test_rand(&rng) * (double)k);
            static const char pick[] = "0123456789 -+.ED\n\r\xff\x00b9";
            mod[at] = (unsigned char)pick[(size_t)(ema_test_rand(&rng) * (sizeof pick - 1))];
        }
        ema_status st = ema_uff_parse("mod.uff", mod, k, &f, NULL);
        assert_true(st == EMA_OK || st == EMA_EFORMAT);
        if (st == EMA_OK)
            ema_uff_file_free(f);
    }
}

/* ---- writing -------------------------------------------------------------------------------- */

static ema_frf_set *random_set(uint64_t *rng, size_t n_freq, size_t n_frf, int coh,
                               ema_frf_type type)
{
    ema_frf_set *s = NULL;
    assert_int_equal(ema_frf_set_alloc(&s, n_freq, n_frf, coh, NULL), EMA_OK);
    s->f0_hz = 3.0 * ema_test_rand(rng);
    s->df_hz = 0.1 + ema_test_rand(rng);
    s->type = type;
    s->exp_window_tau_s = 0.01 + ema_test_rand(rng);
    for (size_t i = 0; i < n_freq * n_frf; i++) {
        double mag = pow(10.0, 6.0 * ema_test_rand(rng) - 3.0);
        s->h[i] = mag * (ema_test_randn(rng) + I * ema_test_randn(rng));
        if (coh)
            s->coherence[i] = ema_test_rand(rng);
    }
    for (size_t i = 0; i < n_frf; i++) {
        s->resp_node[i] = (int)(1 + 1000 * ema_test_rand(rng));
        s->resp_dir[i] = (int)(ema_test_rand(rng) * 7) - 3;
        s->ref_node[i] = (int)(1 + 1000 * ema_test_rand(rng));
        s->ref_dir[i] = -s->resp_dir[i];
    }
    return s;
}

static void frf_set_round_trip(void **state)
{
    (void)state;
    char dir[256], path[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/set.uff", dir);
    uint64_t rng = 0x2385u;
    double worst = 0;
    for (int trial = 0; trial < 6; trial++) {
        int binary = trial % 2, coh = trial < 4;
        ema_frf_type type = (ema_frf_type)(trial % 3);
        ema_frf_set *s = random_set(&rng, 129 + (size_t)trial * 17, 1 + (size_t)trial, coh, type);
        ema_error err;
        assert_int_equal(ema_uff_write_frf_set(path, s, binary, &err), EMA_OK);
        ema_frf_set *r = NULL;
        if (ema_uff_read_frf_set(path, &r, &err) != EMA_OK)
            print_error("%s\n", err.detail);
        assert_non_null(r);
        assert_int_equal(r->n_freq, s->n_freq);
        assert_int_equal(r->n_frf, s->n_frf);
        assert_int_equal(r->type, s->type);
        assert_true(r->f0_hz == s->f0_hz);
        assert_true(r->df_hz == s->df_hz);
        assert_true(r->exp_window_tau_s == s->exp_window_tau_s);
        assert_int_equal(r->coherence != NULL, coh);
        for (size_t i = 0; i < s->n_frf; i++) {
            assert_int_equal(r->resp_node[i], s->resp_node[i]);
            assert_int_equal(r->resp_dir[i], s->resp_dir[i]);
            assert_int_equal(r->ref_node[i], s->ref_node[i]);
            assert_int_equal(r->ref_dir[i], s->ref_dir[i]);
        }
        for (size_t i = 0; i < s->n_freq * s->n_frf; i++) {
            double a[3] = {creal(s->h[i]), cimag(s->h[i]), coh ? s->coherence[i] : 0};
            double b[3] = {creal(r->h[i]), cimag(r->h[i]), coh ? r->coherence[i] : 0};
            for (int c = 0; c < 3; c++) {
                if (binary) {
                    assert_true(a[c] == b[c]);
                } else {
                    /* %20.12E: 13 significant digits, half a unit of the last one */
                    double rel = fabs(a[c] - b[c]) / fabs(a[c] ? a[c] : 1);
                    if (rel > worst)
                        worst = rel;
                    assert_true(rel <= 5.01e-13);
                }
            }
        }
        ema_frf_set_free(s);
        ema_frf_set_free(r);
    }
    assert_true(worst > 0); /* the ASCII path did round to the printed digits */
    remove(path);
    remove(dir);
}

/* The written text follows the fixed columns: checked here by column slicing of the raw lines. */
static void written_ascii_columns(void **state)
{
    (void)state;
    char dir[256], path[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/cols.uff", dir);
    ema_frf_set *s = NULL;
    assert_int_equal(ema_frf_set_alloc(&s, 3, 1, 1, NULL), EMA_OK);
    s->f0_hz = 0;
    s->df_hz = 0.125;
    s->type = EMA_FRF_MOBILITY;
    s->exp_window_tau_s = 0.125;
    s->h[0] = 1.5 - 2.25 * I;
    s->h[1] = -3.0e-7 + 4.0e5 * I;
    s->h[2] = 0;
    s->resp_node[0] = 12, s->resp_dir[0] = -2, s->ref_node[0] = 3, s->ref_dir[0] = 1;
    s->coherence[0] = 1, s->coherence[1] = 0.5, s->coherence[2] = 0.25;
    assert_int_equal(ema_uff_write_frf_set(path, s, 0, NULL), EMA_OK);
    FILE *fp = fopen(path, "r");
    assert_non_null(fp);
    char l[24][128];
    for (int i = 0; i < 24; i++) {
        assert_non_null(fgets(l[i], sizeof l[i], fp));
        l[i][strcspn(l[i], "\n")] = '\0';
    }
    fclose(fp);
    assert_string_equal(l[0], "    -1");
    assert_string_equal(l[1], "    58");
    assert_string_equal(l[5], "ema exp_window_tau_s=1.2500000000000000e-01");
    assert_string_equal(l[6], "ema f0_hz=0.0000000000000000e+00 df_hz=1.2500000000000000e-01");
    /* record 6: 2(I5,I10),2(1X,10A1,I10,I4) */
    assert_int_equal(strlen(l[7]), 80);
    assert_int_equal(atoi((char[]){l[7][0], l[7][1], l[7][2], l[7][3], l[7][4], 0}), 4);
    assert_string_equal(l[7] + 41, "        12  -2 NONE               3   1");
    /* record 7: 3I10,3E13.5 */
    assert_string_equal(l[8], "         6         3         1  0.00000E+00  1.25000E-01  0.00000E+00");
    /* records 8-10: I10,3I5,2(1X,20A1) */
    assert_string_equal(l[9], "        18    0    0    0 Frequency            Hz                  ");
    assert_string_equal(l[10], "        11    1    0    0 Velocity             m/s                 ");
    assert_string_equal(l[11], "        13    0    1    0 Force                N                   ");
    /* record 12: 4E20.12 */
    assert_string_equal(l[13], "  1.500000000000E+00 -2.250000000000E+00 -3.000000000000E-07"
                               "  4.000000000000E+05");
    assert_string_equal(l[14], "  0.000000000000E+00  0.000000000000E+00");
    assert_string_equal(l[15], "    -1");
    assert_string_equal(l[16], "    -1");
    assert_int_equal(strncmp(l[23], "    6         2", 15), 0); /* coherence, function id 2 */
    ema_frf_set_free(s);
    remove(path);
    remove(dir);
}

static void write_refuses_nan_and_bad_axes(void **state)
{
    (void)state;
    char dir[256], path[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/nan.uff", dir);
    ema_frf_set *s = NULL;
    assert_int_equal(ema_frf_set_alloc(&s, 4, 2, 1, NULL), EMA_OK);
    s->df_hz = 1;
    s->h[6] = NAN;
    ema_error err;
    assert_int_equal(ema_uff_write_frf_set(path, s, 0, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "FRF 2, line 3"));
    assert_int_equal(access(path, F_OK), -1);
    s->h[6] = 0;
    s->coherence[1] = INFINITY;
    assert_int_equal(ema_uff_write_frf_set(path, s, 1, &err), EMA_EINVAL);
    s->coherence[1] = 0;
    s->exp_window_tau_s = NAN;
    assert_int_equal(ema_uff_write_frf_set(path, s, 1, &err), EMA_EINVAL);
    s->exp_window_tau_s = 0;
    s->df_hz = 0;
    assert_int_equal(ema_uff_write_frf_set(path, s, 1, &err), EMA_EINVAL);
    assert_int_equal(access(path, F_OK), -1);
    ema_frf_set_free(s);
    ema_uff_58 r;
    memset(&r, 0, sizeof r);
    double y[2] = {1, NAN};
    r.ordinate_type = 4, r.n = 2, r.even = 1, r.dx = 1, r.y = y;
    assert_int_equal(ema_uff_write_58(path, &r, 1, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "value 2"));
    assert_int_equal(access(path, F_OK), -1);
    remove(dir);
}

static void records_round_trip_every_layout(void **state)
{
    (void)state;
    char dir[256], path[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/rec.uff", dir);
    enum { N = 11 };
    double x[N], y[2 * N];
    uint64_t rng = 77;
    for (int i = 0; i < N; i++)
        x[i] = 0.5 * i + 0.25 * i * i;
    for (int i = 0; i < 2 * N; i++)
        y[i] = ema_test_randn(&rng) * 1e3;
    ema_uff_58 rec[8];
    memset(rec, 0, sizeof rec);
    for (int k = 0; k < 8; k++) {
        static const int ord[4] = {2, 4, 5, 6};
        rec[k].ordinate_type = ord[k % 4];
        rec[k].even = k < 4;
        rec[k].n = N;
        rec[k].x0 = 1.5;
        rec[k].dx = 0.75;
        rec[k].x = rec[k].even ? NULL : x;
        rec[k].y = y;
        rec[k].function_type = 1 + k;
        snprintf(rec[k].id[0], sizeof rec[k].id[0], "layout %d", k);
    }
    for (int binary = 0; binary < 2; binary++) {
        for (int k = 0; k < 8; k++)
            rec[k].binary = binary;
        ema_error err;
        assert_int_equal(ema_uff_write_58(path, rec, 8, &err), EMA_OK);
        ema_uff_file *f = read_ok(path);
        assert_int_equal(f->n_58, 8);
        for (int k = 0; k < 8; k++) {
            const ema_uff_58 *r = &f->d58[k];
            assert_int_equal(r->ordinate_type, rec[k].ordinate_type);
            assert_int_equal(r->even, rec[k].even);
            assert_int_equal(r->binary, binary);
            assert_int_equal(r->function_type, 1 + k);
            int single = rec[k].ordinate_type == 2 || rec[k].ordinate_type == 5;
            int ny = rec[k].ordinate_type >= 5 ? 2 * N : N;
            /* ASCII: E13.5 (single; uneven abscissa) or E20.12; binary: float or exact */
            double ty = binary ? (single ? 6e-8 : 0) : (single ? 5.01e-6 : 5.01e-13);
            double tx = binary ? (single ? 6e-8 : 0) : 5.01e-6;
            for (int i = 0; i < ny; i++)
                assert_close(r->y[i], y[i], ty, 0);
            if (!r->even)
                for (int i = 0; i < N; i++)
                    assert_close(r->x[i], x[i], tx, 0);
            else
                assert_close(r->dx, 0.75, 0, 0);
        }
        ema_uff_file_free(f);
    }
    remove(path);
    remove(dir);
}

static void frf_set_axes_must_agree(void **state)
{
    (void)state;
    char dir[256], path[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/axes.uff", dir);
    double y[8] = {1, 2, 3, 4, 5, 6, 7, 8};
    ema_uff_58 rec[3];
    memset(rec, 0, sizeof rec);
    for (int k = 0; k < 3; k++) {
        rec[k].function_type = k == 1 ? 1 : 4;
        rec[k].ordinate_type = 6;
        rec[k].even = 1;
        rec[k].n = 4;
        rec[k].dx = k == 2 ? 0.5 : 1.0;
        rec[k].y = y;
    }
    ema_error err;
    assert_int_equal(ema_uff_write_58(path, rec, 3, &err), EMA_OK);
    ema_frf_set *s = NULL;
    assert_int_equal(ema_uff_read_frf_set(path, &s, &err), EMA_EDIM);
    assert_null(s);
    assert_non_null(strstr(err.detail, "dataset 58 #3"));
    assert_non_null(strstr(err.detail, "dataset 58 #1"));
    /* the time record in between is no FRF and does not count */
    rec[2].dx = 1.0;
    assert_int_equal(ema_uff_write_58(path, rec, 3, &err), EMA_OK);
    assert_int_equal(ema_uff_read_frf_set(path, &s, &err), EMA_OK);
    assert_int_equal(s->n_frf, 2);
    assert_null(s->coherence);
    ema_frf_set_free(s);
    assert_int_equal(ema_uff_read_frf_set("/nonexistent/x.uff", &s, &err), EMA_EIO);
    assert_non_null(strstr(err.detail, "/nonexistent/x.uff"));
    remove(path);
    remove(dir);
}

static void modes_written_as_dataset_55(void **state)
{
    (void)state;
    char dir[256], path[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/modes.uff", dir);
    ema_mode_set *ms = NULL;
    assert_int_equal(ema_mode_set_alloc(&ms, 3, 5, NULL), EMA_OK);
    strcpy(ms->scaling, "unity-modal-a");
    strcpy(ms->method, "lsce");
    static const int node[5] = {4, 4, 9, 9, 2}, dirn[5] = {1, -3, 2, 3, 1};
    for (int j = 0; j < 5; j++)
        ms->dof_node[j] = node[j], ms->dof_dir[j] = dirn[j];
    uint64_t rng = 99;
    for (int m = 0; m < 3; m++) {
        ms->modes[m].frequency_hz = 41.3 * (m + 1) + ema_test_rand(&rng);
        ms->modes[m].damping_ratio = 0.002 + 0.03 * ema_test_rand(&rng);
        for (int j = 0; j < 5; j++)
            ms->modes[m].shape[j] = ema_test_randn(&rng) + I * ema_test_randn(&rng);
    }
    ema_error err;
    assert_int_equal(ema_uff_write_modes(path, ms, &err), EMA_OK);
    ema_uff_file *f = read_ok(path);
    assert_int_equal(f->n_55, 3);
    for (int m = 0; m < 3; m++) {
        const ema_uff_55 *d = &f->d55[m];
        const ema_mode *md = &ms->modes[m];
        assert_int_equal(d->analysis_type, 3);
        assert_int_equal(d->data_type, 5);
        assert_int_equal(d->n_per_node, 3);
        assert_int_equal(d->mode_number, m + 1);
        /* exact through the ID line; the eigenvalue of record 8 to its 6 digits */
        assert_true(d->frequency_hz == md->frequency_hz);
        assert_true(d->damping_ratio == md->damping_ratio);
        double w = 2 * M_PI * md->frequency_hz, z = md->damping_ratio;
        assert_close(d->reals[0], -z * w, 5.01e-6, 0);
        assert_close(d->reals[1], w * sqrt(1 - z * z), 5.01e-6, 0);
        assert_close(d->reals[2], 1.0, 0, 0); /* unity modal A */
        assert_close(d->reals[3], 0.0, 0, 0);
        assert_close(hypot(d->reals[0], d->reals[1]) / (2 * M_PI), md->frequency_hz, 1e-5, 0);
        assert_int_equal(d->n_nodes, 3);
        assert_int_equal(d->node[0], 4);
        assert_int_equal(d->node[1], 9);
        assert_int_equal(d->node[2], 2);
        for (int j = 0; j < 5; j++) {
            size_t k = (size_t)(j < 2 ? 0 : j < 4 ? 1 : 2);
            int slot = abs(dirn[j]) - 1, sg = dirn[j] < 0 ? -1 : 1;
            double complex want = sg * md->shape[j];
            const double *v = d->values + 2 * (k * 3 + (size_t)slot);
            assert_close(v[0], creal(want), 5.01e-6, 0);
            assert_close(v[1], cimag(want), 5.01e-6, 0);
        }
        /* DOFs not measured are zero: node 4 has no +y */
        assert_close(d->values[2 * 1], 0, 0, 0);
    }
    ema_uff_file_free(f);
    /* back into a mode set: DOFs by node, then direction; the -z DOF comes back as +z negated */
    ema_mode_set *rs = NULL;
    assert_int_equal(ema_uff_read_modes(path, &rs, &err), EMA_OK);
    assert_int_equal(rs->n_modes, 3);
    assert_int_equal(rs->n_dof, 5);
    static const int rnode[5] = {4, 4, 9, 9, 2}, rdir[5] = {1, 3, 2, 3, 1}, from[5] = {0, 1, 2, 3, 4};
    for (int j = 0; j < 5; j++) {
        assert_int_equal(rs->dof_node[j], rnode[j]);
        assert_int_equal(rs->dof_dir[j], rdir[j]);
    }
    for (int m = 0; m < 3; m++) {
        assert_true(rs->modes[m].frequency_hz == ms->modes[m].frequency_hz);
        assert_true(rs->modes[m].damping_ratio == ms->modes[m].damping_ratio);
        for (int j = 0; j < 5; j++) {
            double complex want = ms->modes[m].shape[from[j]] * (dirn[from[j]] < 0 ? -1 : 1);
            assert_close(creal(rs->modes[m].shape[j]), creal(want), 5.01e-6, 0);
            assert_close(cimag(rs->modes[m].shape[j]), cimag(want), 5.01e-6, 0);
        }
    }
    ema_mode_set_free(rs);
    ms->modes[1].damping_ratio = NAN;
    assert_int_equal(ema_uff_write_modes(path, ms, &err), EMA_EINVAL);
    ms->modes[1].damping_ratio = 0.01;
    ms->dof_dir[1] = 1; /* same node and direction as DOF 1 */
    assert_int_equal(ema_uff_write_modes(path, ms, &err), EMA_EINVAL);
    ema_mode_set_free(ms);
    remove(path);
    remove(dir);
}

/* The measured roving-hammer accelerances: written as UFF (both variants) and read back; the CSV
 * text is the reference. */
static void measured_frfs_round_trip(void **state)
{
    (void)state;
    ema_frf_set *s = NULL;
    assert_int_equal(ema_frf_set_alloc(&s, 1001, 3, 0, NULL), EMA_OK);
    s->f0_hz = 0;
    s->df_hz = 1;
    s->type = EMA_FRF_ACCELERANCE;
    for (int k = 0; k < 3; k++) {
        char rel[128], path[1024], line[256];
        snprintf(rel, sizeof rel, "frf-roving3/accelerance_ref%d_rsp1.csv", k + 1);
        FILE *fp = fopen(ema_test_data(path, sizeof path, rel), "r");
        assert_non_null(fp);
        assert_non_null(fgets(line, sizeof line, fp));
        for (int l = 0; l < 1001; l++) {
            double f, re, im;
            assert_non_null(fgets(line, sizeof line, fp));
            assert_int_equal(sscanf(line, "%lf,%lf,%lf", &f, &re, &im), 3);
            assert_close(f, l, 0, 0);
            s->h[(size_t)k * 1001 + (size_t)l] = re + I * im;
        }
        fclose(fp);
        s->resp_node[k] = 1, s->resp_dir[k] = 3, s->ref_node[k] = k + 1, s->ref_dir[k] = 3;
    }
    char dir[256], path[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/measured.uff", dir);
    for (int binary = 0; binary < 2; binary++) {
        ema_error err;
        assert_int_equal(ema_uff_write_frf_set(path, s, binary, &err), EMA_OK);
        ema_frf_set *r = NULL;
        assert_int_equal(ema_uff_read_frf_set(path, &r, &err), EMA_OK);
        assert_int_equal(r->n_frf, 3);
        assert_int_equal(r->n_freq, 1001);
        assert_int_equal(r->type, EMA_FRF_ACCELERANCE);
        assert_int_equal(r->ref_node[2], 3);
        for (size_t i = 0; i < 3 * 1001; i++) {
            assert_close(creal(r->h[i]), creal(s->h[i]), binary ? 0 : 5.01e-13, 0);
            assert_close(cimag(r->h[i]), cimag(s->h[i]), binary ? 0 : 5.01e-13, 0);
        }
        /* the driving point's largest magnitude stays at its first resonance line */
        size_t at = 100;
        for (size_t l = 101; l < 200; l++)
            if (cabs(r->h[l]) > cabs(r->h[at]))
                at = l;
        assert_true(at >= 138 && at <= 146);
        ema_frf_set_free(r);
    }
    ema_frf_set_free(s);
    remove(path);
    remove(dir);
}

/* The UFF double layout of the writer, ema_format_e20_lines, against printf's "%20.12E" to the
 * character, four numbers to a line (and one and three): 1.5 million random values over the
 * decades of FRFs and beyond (two- and three-digit exponents, both signs), every power of ten from
 * 1e-30 to 1e30 and its neighbours (where the exponent estimate changes), exact and near ties at
 * the 13th digit in every scaling the fast path meets (m + 1/2 for 13-digit m, divided by
 * 10^j), values that round up into the next decade, 14-digit scalings (exponent estimated one
 * too low), zeros of both signs, subnormals, the ends of the range, infinities and NaN. */
static size_t e20_lines_vs_printf(const double *v, size_t n, size_t per, char *got, char *want)
{
    size_t ng = ema_format_e20_lines(got, v, n, per), nw = 0;
    for (size_t i = 0; i < n; i++) {
        nw += (size_t)snprintf(want + nw, 32, "%20.12E", v[i]);
        if ((i + 1) % per == 0 || i + 1 == n)
            want[nw++] = '\n';
    }
    if (ng == nw && memcmp(got, want, ng) == 0)
        return 0;
    /* the first number that differs */
    for (size_t i = 0; i < n; i++) {
        char a[32], b[32];
        ema_format_e20_lines(a, &v[i], 1, 1);
        snprintf(b, sizeof b, "%20.12E\n", v[i]);
        if (strncmp(a, b, strlen(b)) != 0) {
            print_error("%a (%.17g): \"%.21s\", printf \"%s\"\n", v[i], v[i], a, b);
            break;
        }
    }
    return 1;
}

static void e20_lines_match_printf(void **state)
{
    (void)state;
    enum { CH = 4096 };
    uint64_t rng = 0xD1B54A32D192ED03ULL;
    double *v = malloc(CH * sizeof *v);
    char *got = malloc(CH * 22 + 1), *want = malloc(CH * 22 + 64);
    assert_non_null(v);
    assert_non_null(got);
    assert_non_null(want);
    size_t nv = 0, bad = 0, total = 0;
    const size_t pers[] = {4, 1, 3};
#define PUT(x)                                                                                     \
    do {                                                                                           \
        v[nv++] = (x);                                                                             \
        if (nv == CH) {                                                                            \
            bad += e20_lines_vs_printf(v, nv, pers[total / CH % 3], got, want);                    \
            total += nv;                                                                           \
            nv = 0;                                                                                \
        }                                                                                          \
    } while (0)
    for (int i = 0; i < 1500000; i++) {
        double u = ema_test_rand(&rng) * 2 - 1, w = ema_test_rand(&rng);
        /* mostly the decades of FRFs and coherence, some far out */
        double ex = i % 8 ? floor(w * 30 - 15) : floor(w * 600 - 300);
        PUT(u * pow(10.0, ex));
    }
    for (int e = -30; e <= 30; e++) {
        double p = pow(10.0, e);
        PUT(p);
        PUT(-p);
        PUT(nextafter(p, 0.0));
        PUT(nextafter(p, INFINITY));
        PUT(-nextafter(p, 0.0));
    }
    for (int i = 0; i < 200000; i++) {
        double m = floor(1e12 + ema_test_rand(&rng) * 9e12);
        int j = (int)(ema_test_rand(&rng) * 40) - 16;
        double t = (m + 0.5) / pow(10.0, j);
        PUT(t);
        PUT(nextafter(t, 0.0));
        PUT(-nextafter(t, INFINITY));
        /* just below a decade: rounds up into the next one */
        PUT((1e13 - 0.5 + ema_test_rand(&rng)) / pow(10.0, j));
        /* an exact tie of a 13-digit integer scaled by a power of two */
        PUT((m + 0.5) * ldexp(1.0, (int)(ema_test_rand(&rng) * 20) - 10));
    }
    const double special[] = {0.0, -0.0, DBL_MIN, -DBL_MIN, DBL_TRUE_MIN, 4e-320, DBL_MAX,
                              -DBL_MAX, INFINITY, -INFINITY, NAN, 1e-10, 9.99999999999995e-11,
                              9.9999999999995e12, 9.99999999999949e12, 1e13, 1e14, 0.5, 1.5,
                              2.5, 123456789012.5, 1234567.25};
    for (size_t i = 0; i < sizeof special / sizeof special[0]; i++) {
        PUT(special[i]);
        PUT(nextafter(special[i], INFINITY));
        PUT(nextafter(special[i], -INFINITY));
    }
    if (nv) {
        bad += e20_lines_vs_printf(v, nv, 4, got, want);
        total += nv;
    }
#undef PUT
    print_message("# %zu numbers in lines of %%20.12E, %zu blocks of %d differ from printf\n",
                  total, bad, CH);
    assert_int_equal(bad, 0);
    free(v);
    free(got);
    free(want);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(fixture_ascii_time_data),
        cmocka_unit_test(fixture_binary_single_matches_ascii),
        cmocka_unit_test(fixture_binary_double_sine),
        cmocka_unit_test(fixture_frf_with_non_ascii_unit),
        cmocka_unit_test(fixture_psd_uneven),
        cmocka_unit_test(fixture_short_last_line),
        cmocka_unit_test(fixture_truncated_record_rejected),
        cmocka_unit_test(fixture_modes_translation),
        cmocka_unit_test(fixture_modes_rotation),
        cmocka_unit_test(fixture_nodes_and_skipped),
        cmocka_unit_test(binary_big_endian_double_complex),
        cmocka_unit_test(binary_byte_count_of_other_writers),
        cmocka_unit_test(binary_single_both_orders),
        cmocka_unit_test(ascii_quirks),
        cmocka_unit_test(e20_lines_match_printf),
        cmocka_unit_test(malformed_input_rejected),
        cmocka_unit_test(malformed_binary_rejected),
        cmocka_unit_test(truncations_and_corruptions_never_crash),
        cmocka_unit_test(frf_set_round_trip),
        cmocka_unit_test(written_ascii_columns),
        cmocka_unit_test(write_refuses_nan_and_bad_axes),
        cmocka_unit_test(records_round_trip_every_layout),
        cmocka_unit_test(frf_set_axes_must_agree),
        cmocka_unit_test(modes_written_as_dataset_55),
        cmocka_unit_test(measured_frfs_round_trip),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
