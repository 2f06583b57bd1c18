/* Universal File Format writer: datasets 58 and 58b from records or FRF sets, datasets 55 from
 * mode sets. Fields have exactly the widths the format defines, so that fixed-column readers
 * read them; the values ema needs at full precision go into ID lines as well (docs/uff.md).
 * Also the other direction at set level: FRF sets and mode sets from parsed datasets (the
 * parsing itself is in uff.c). */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ema/io.h"
#include "ema/uff.h"
#include "internal.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

/* What a UFF file is written through: one buffer for the whole file, handed to fwrite every
 * 256 KiB, headers, numbers and binary records alike. */
#define TEXT_OUT_BYTES (256u * 1024u)

typedef struct {
    FILE *fp;
    size_t n;
    char *b;             /* TEXT_OUT_BYTES */
} text_out;

static void text_flush(text_out *t)
{
    if (t->n)
        fwrite(t->b, 1, t->n, t->fp);
    t->n = 0;
}

/* Room for need more characters (need <= TEXT_OUT_BYTES). */
static char *text_room(text_out *t, size_t need)
{
    if (t->n + need > TEXT_OUT_BYTES)
        text_flush(t);
    return t->b + t->n;
}

/* One line of at most 255 characters, printf-style. */
static void text_printf(text_out *t, const char *fmt, ...) EMA_PRINTF(2, 3);

static void text_printf(text_out *t, const char *fmt, ...)
{
    char *o = text_room(t, 256);
    va_list ap;
    va_start(ap, fmt);
    int k = vsnprintf(o, 256, fmt, ap);
    va_end(ap);
    t->n += k < 0 ? 0 : k > 255 ? 255 : (size_t)k;
}

/* One fixed-width E-format number (ema_format_e_row: printf's "%W.PE" without its cost). */
static void put_e(text_out *t, double v, int width, int prec)
{
    t->n += ema_format_e_row(text_room(t, 64), &v, 1, width, prec);
}

static void put_nl(text_out *t)
{
    *text_room(t, 1) = '\n';
    t->n++;
}

/* Copy at most width bytes of s, control bytes as blanks; "NONE" when empty. */
static void clean(char *dst, size_t width, const char *s)
{
    size_t k = 0;
    if (s)
        for (; s[k] && k < width; k++) {
            unsigned char ch = (unsigned char)s[k];
            dst[k] = (ch < 0x20 || ch == 0x7f) ? ' ' : (char)ch;
        }
    while (k && dst[k - 1] == ' ')
        k--;
    dst[k] = '\0';
    if (k == 0)
        ema_strlcpy(dst, "NONE", width + 1);
}

static int fits(long long v, long long lo, long long hi)
{
    return v >= lo && v <= hi;
}

static ema_status check_58(const ema_uff_58 *r, size_t idx, ema_error *err)
{
    const char *what = "record";
    if (r->ordinate_type != 2 && r->ordinate_type != 4 && r->ordinate_type != 5 &&
        r->ordinate_type != 6)
        return ema_fail(err, EMA_EINVAL, "%s %zu: ordinate type %d: expected 2, 4, 5 or 6", what,
                        idx + 1, r->ordinate_type);
    if (r->n < 1 || r->n > 999999999 || !r->y || (!r->even && !r->x))
        return ema_fail(err, EMA_EINVAL, "%s %zu: %zu values (or no data): expected 1 to "
                        "999999999", what, idx + 1, r->n);
    if (!fits(r->function_type, -9999, 99999) || !fits(r->version, -9999, 99999) ||
        !fits(r->function_id, -999999999, 2147483647) ||
        !fits(r->load_case, -999999999, 2147483647) ||
        !fits(r->resp_node, -999999999, 2147483647) ||
        !fits(r->ref_node, -999999999, 2147483647) || !fits(r->resp_dir, -999, 9999) ||
        !fits(r->ref_dir, -999, 9999))
        return ema_fail(err, EMA_EINVAL, "%s %zu: a record 6 field does not fit its width", what,
                        idx + 1);
    for (int a = 0; a < 4; a++)
        if (!fits(r->axis[a].data_type, -999999999, 2147483647) ||
            !fits(r->axis[a].length_exp, -9999, 99999) ||
            !fits(r->axis[a].force_exp, -9999, 99999) || !fits(r->axis[a].temp_exp, -9999, 99999))
            return ema_fail(err, EMA_EINVAL, "%s %zu: a record %d field does not fit its width",
                            what, idx + 1, 8 + a);
    if (!isfinite(r->x0) || !isfinite(r->dx) || !isfinite(r->z))
        return ema_fail(err, EMA_EINVAL, "%s %zu: abscissa start, increment or z value is NaN or "
                        "Inf", what, idx + 1);
    int cplx = r->ordinate_type >= 5, single = r->ordinate_type == 2 || r->ordinate_type == 5;
    size_t ny = r->n * (cplx ? 2u : 1u);
    for (size_t i = 0; i < ny; i++)
        if (!isfinite(r->y[i]) || (single && fabs(r->y[i]) > FLT_MAX))
            return ema_fail(err, EMA_EINVAL, "%s %zu: value %zu is %g: expected a finite number%s",
                            what, idx + 1, i / (cplx ? 2 : 1) + 1, r->y[i],
                            single ? " within single precision" : "");
    if (!r->even)
        for (size_t i = 0; i < r->n; i++)
            if (!isfinite(r->x[i]) || (single && fabs(r->x[i]) > FLT_MAX))
                return ema_fail(err, EMA_EINVAL, "%s %zu: abscissa value %zu is %g: expected a "
                                "finite number", what, idx + 1, i + 1, r->x[i]);
    return EMA_OK;
}

/* n values little-endian, as 32-bit floats (single) or 64-bit doubles. */
static void put_le(text_out *t, const double *v, size_t n, int single)
{
    for (size_t i = 0; i < n; i++) {
        unsigned char *o = (unsigned char *)text_room(t, 8);
        if (single) {
            float f = (float)v[i];
            uint32_t u;
            memcpy(&u, &f, sizeof u);
            for (int b = 0; b < 4; b++)
                o[b] = (unsigned char)(u >> (8 * b));
            t->n += 4;
        } else {
            uint64_t u;
            memcpy(&u, &v[i], sizeof u);
#if defined(__BYTE_ORDER__) && defined(__ORDER_LITTLE_ENDIAN__) &&                                 \
    __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
            memcpy(o, &u, 8);
#else
            for (int b = 0; b < 8; b++)
                o[b] = (unsigned char)(u >> (8 * b));
#endif
            t->n += 8;
        }
    }
}

/* Are v[0..n) all finite? v - v is +0 exactly for a finite v, NaN otherwise: the bits of every
 * difference are or-ed (two at a time with SSE2). */
static int all_finite(const double *v, size_t n)
{
    size_t i = 0;
    uint64_t acc = 0;
#if defined(__SSE2__)
    __m128d a0 = _mm_setzero_pd(), a1 = _mm_setzero_pd();
    for (; i + 4 <= n; i += 4) {
        __m128d x0 = _mm_loadu_pd(v + i), x1 = _mm_loadu_pd(v + i + 2);
        a0 = _mm_or_pd(a0, _mm_sub_pd(x0, x0));
        a1 = _mm_or_pd(a1, _mm_sub_pd(x1, x1));
    }
    a0 = _mm_or_pd(a0, a1);
    if (_mm_movemask_epi8(_mm_cmpeq_epi32(_mm_castpd_si128(a0), _mm_setzero_si128())) != 0xffff)
        return 0;
#endif
    for (; i < n; i++) {
        double d = v[i] - v[i];
        uint64_t u;
        memcpy(&u, &d, sizeof u);
        acc |= u;
    }
    return acc == 0;
}

/* Record 12 in ASCII, in the layouts of docs/uff.md. */
static void put_values(text_out *t, const ema_uff_58 *r, size_t per, size_t total, int cplx,
                       int single)
{
    if (single) {
        size_t col = 0;
        for (size_t i = 0; i < r->n; i++)
            for (size_t j = 0; j < per; j++) {
                double v = r->even ? r->y[i * per + j]
                           : j == 0 ? r->x[i] : r->y[i * (per - 1) + j - 1];
                put_e(t, v, 13, 5);
                if (++col == 6)
                    put_nl(t), col = 0;
            }
        if (col)
            put_nl(t);
    } else if (r->even) {
        /* four E20.12 numbers per line, up to 1024 lines at a time */
        for (size_t i = 0; i < total; i += 4096) {
            size_t m = total - i < 4096 ? total - i : 4096;
            char *o = text_room(t, 21 * 4096 + 1);
            t->n += ema_format_e20_lines(o, r->y + i, m, 4);
        }
    } else if (!cplx) {
        for (size_t i = 0; i < r->n; i++) {
            put_e(t, r->x[i], 13, 5);
            put_e(t, r->y[i], 20, 12);
            if (i % 2 == 1 || i + 1 == r->n)
                put_nl(t);
        }
    } else {
        for (size_t i = 0; i < r->n; i++)
        {
            put_e(t, r->x[i], 13, 5);
            put_e(t, r->y[2 * i], 20, 12);
            put_e(t, r->y[2 * i + 1], 20, 12);
            put_nl(t);
        }
    }
}

/* One dataset 58 / 58b (already checked). */
static void put_58(text_out *t, const ema_uff_58 *r)
{
    int cplx = r->ordinate_type >= 5, single = r->ordinate_type == 2 || r->ordinate_type == 5;
    size_t per = (cplx ? 2u : 1u) + (r->even ? 0u : 1u);
    size_t total = r->n * per;
    char s[96], s2[96];
    text_printf(t, "%6d\n", -1);
    if (r->binary)
        text_printf(t, "%6d%c%6d%6d%12d%12zu%6d%6d%12d%12d\n", 58, 'b', 1, 2, 11,
                    total * (single ? 4u : 8u), 0, 0, 0, 0);
    else
        text_printf(t, "%6d\n", 58);
    for (int k = 0; k < 5; k++) {
        clean(s, 80, r->id[k]);
        text_printf(t, "%s\n", s);
    }
    clean(s, 10, r->resp_entity);
    clean(s2, 10, r->ref_entity);
    text_printf(t, "%5d%10d%5d%10d %-10s%10d%4d %-10s%10d%4d\n", r->function_type,
                r->function_id, r->version, r->load_case, s, r->resp_node, r->resp_dir, s2,
                r->ref_node, r->ref_dir);
    text_printf(t, "%10d%10zu%10d", r->ordinate_type, r->n, r->even ? 1 : 0);
    put_e(t, r->even ? r->x0 : 0.0, 13, 5);
    put_e(t, r->even ? r->dx : 0.0, 13, 5);
    put_e(t, r->z, 13, 5);
    put_nl(t);
    for (int a = 0; a < 4; a++) {
        clean(s, 20, r->axis[a].label);
        clean(s2, 20, r->axis[a].units);
        text_printf(t, "%10d%5d%5d%5d %-20s %-20s\n", r->axis[a].data_type,
                    r->axis[a].length_exp, r->axis[a].force_exp, r->axis[a].temp_exp, s, s2);
    }
    /* interleave abscissa and ordinate as the data record holds them */
    if (r->binary) {
        if (r->even) {
            put_le(t, r->y, total, single);
        } else {
            for (size_t i = 0; i < r->n; i++) {
                double v[3] = {r->x[i], r->y[i * (per - 1)], cplx ? r->y[2 * i + 1] : 0.0};
                put_le(t, v, per, single);
            }
        }
    } else {
        put_values(t, r, per, total, cplx, single);
    }
    text_printf(t, "%6d\n", -1);
}

/* Open path as an output file with its buffer (released by text_close). */
static ema_status text_open(text_out *t, ema_outfile *of, const char *path, ema_error *err)
{
    t->n = 0;
    t->b = malloc(TEXT_OUT_BYTES);
    if (!t->b)
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path ? path : "");
    ema_status st = ema_outfile_open(of, path, err);
    if (st) {
        free(t->b);
        t->b = NULL;
        return st;
    }
    t->fp = of->fp;
    return EMA_OK;
}

/* Flush, commit (or abort on failure) and release. */
static ema_status text_close(text_out *t, ema_outfile *of, ema_error *err)
{
    text_flush(t);
    free(t->b);
    t->b = NULL;
    ema_status st = ema_outfile_commit(of, err);
    if (st)
        ema_outfile_abort(of);
    return st;
}

ema_status ema_uff_write_58(const char *path, const ema_uff_58 *rec, size_t n, ema_error *err)
{
    if (!rec || n == 0)
        return ema_fail(err, EMA_EINVAL, "%s: no dataset to write", path ? path : "");
    for (size_t i = 0; i < n; i++) {
        ema_status st = check_58(&rec[i], i, err);
        if (st) {
            ema_error_prefix(err, "%s", path ? path : "");
            return st;
        }
    }
    ema_outfile of;
    text_out t;
    ema_status st = text_open(&t, &of, path, err);
    if (st)
        return st;
    for (size_t i = 0; i < n; i++)
        put_58(&t, &rec[i]);
    return text_close(&t, &of, err);
}

/* ---- FRF sets ------------------------------------------------------------------------------- */

/* Ordinate numerator (record 9) of each FRF type: specific data type and unit. The length
 * exponent is 1 for all three (response in metres per second^k), the force exponent belongs to
 * the denominator (record 10, excitation force, N). */
static void frf_axes(ema_frf_type type, ema_uff_axis axis[4])
{
    memset(axis, 0, 4 * sizeof *axis);
    axis[0].data_type = 18;
    ema_strlcpy(axis[0].label, "Frequency", sizeof axis[0].label);
    ema_strlcpy(axis[0].units, "Hz", sizeof axis[0].units);
    axis[1].length_exp = 1;
    switch (type) {
    case EMA_FRF_MOBILITY:
        axis[1].data_type = 11;
        ema_strlcpy(axis[1].label, "Velocity", sizeof axis[1].label);
        ema_strlcpy(axis[1].units, "m/s", sizeof axis[1].units);
        break;
    case EMA_FRF_RECEPTANCE:
        axis[1].data_type = 8;
        ema_strlcpy(axis[1].label, "Displacement", sizeof axis[1].label);
        ema_strlcpy(axis[1].units, "m", sizeof axis[1].units);
        break;
    default:
        axis[1].data_type = 12;
        ema_strlcpy(axis[1].label, "Acceleration", sizeof axis[1].label);
        ema_strlcpy(axis[1].units, "m/s^2", sizeof axis[1].units);
        break;
    }
    axis[2].data_type = 13;
    axis[2].force_exp = 1;
    ema_strlcpy(axis[2].label, "Force", sizeof axis[2].label);
    ema_strlcpy(axis[2].units, "N", sizeof axis[2].units);
}

ema_status ema_uff_write_frf_set(const char *path, const ema_frf_set *set, int binary,
                                 ema_error *err)
{
    if (!set || set->n_freq < 1 || set->n_frf < 1 || !set->h || !set->resp_node ||
        !set->resp_dir || !set->ref_node || !set->ref_dir)
        return ema_fail(err, EMA_EINVAL, "%s: empty FRF set", path ? path : "");
    if (!(set->df_hz > 0) || !isfinite(set->df_hz) || !(set->f0_hz >= 0) ||
        !isfinite(set->f0_hz))
        return ema_fail(err, EMA_EINVAL, "%s: frequency axis from %g Hz, %g Hz apart: expected "
                        "a finite start >= 0 and spacing > 0", path, set->f0_hz, set->df_hz);
    if (!(set->exp_window_tau_s >= 0) || !isfinite(set->exp_window_tau_s))
        return ema_fail(err, EMA_EINVAL, "%s: exp_window_tau_s = %g: expected finite >= 0", path,
                        set->exp_window_tau_s);
    if ((int)set->type < 0 || (int)set->type > 2)
        return ema_fail(err, EMA_EINVAL, "%s: unknown FRF type %d", path, (int)set->type);
    size_t nv = set->n_freq * set->n_frf;
    int finite = all_finite((const double *)set->h, 2 * nv) &&
                 (!set->coherence || all_finite(set->coherence, nv));
    for (size_t i = 0; i < nv && !finite; i++) {
        if (!isfinite(creal(set->h[i])) || !isfinite(cimag(set->h[i])))
            return ema_fail(err, EMA_EINVAL, "%s: FRF %zu, line %zu is NaN or Inf", path,
                            i / set->n_freq + 1, i % set->n_freq + 1);
        if (set->coherence && !isfinite(set->coherence[i]))
            return ema_fail(err, EMA_EINVAL, "%s: coherence %zu, line %zu is NaN or Inf", path,
                            i / set->n_freq + 1, i % set->n_freq + 1);
    }
    ema_uff_58 r;
    memset(&r, 0, sizeof r);
    r.binary = binary ? 1 : 0;
    r.even = 1;
    r.n = set->n_freq;
    r.x0 = set->f0_hz;
    r.dx = set->df_hz;
    snprintf(r.id[1], sizeof r.id[1], "written by ema %s", ema_version());
    snprintf(r.id[4], sizeof r.id[4], "ema f0_hz=%.16e df_hz=%.16e", set->f0_hz, set->df_hz);
    for (size_t i = 0; i < set->n_frf; i++)
        if (!fits(set->resp_node[i], -999999999, 2147483647) ||
            !fits(set->ref_node[i], -999999999, 2147483647) || !fits(set->resp_dir[i], -999, 9999) ||
            !fits(set->ref_dir[i], -999, 9999))
            return ema_fail(err, EMA_EINVAL, "%s: FRF %zu: node %d dir %d / node %d dir %d does "
                            "not fit the UFF fields (I10, I4)", path, i + 1, set->resp_node[i],
                            set->resp_dir[i], set->ref_node[i], set->ref_dir[i]);
    ema_outfile of;
    text_out t;
    ema_status st = text_open(&t, &of, path, err);
    if (st)
        return st;
    for (int pass = 0; pass < (set->coherence ? 2 : 1); pass++) {
        for (size_t i = 0; i < set->n_frf; i++) {
            r.resp_node = set->resp_node[i];
            r.ref_node = set->ref_node[i];
            r.resp_dir = set->resp_dir[i];
            r.ref_dir = set->ref_dir[i];
            r.function_id = (int)((size_t)pass * set->n_frf + i + 1);
            if (pass == 0) {
                r.function_type = EMA_UFF_FN_FRF;
                r.ordinate_type = EMA_UFF_COMPLEX_DOUBLE;
                r.y = (double *)(set->h + i * set->n_freq);
                frf_axes(set->type, r.axis);
                snprintf(r.id[0], sizeof r.id[0], "%s node %d dir %d / node %d dir %d",
                         ema_frf_type_name(set->type), r.resp_node, r.resp_dir, r.ref_node,
                         r.ref_dir);
                snprintf(r.id[3], sizeof r.id[3], "ema exp_window_tau_s=%.16e",
                         set->exp_window_tau_s);
                if (set->band_drop_db > 0)
                    snprintf(r.id[2], sizeof r.id[2], "ema band_drop_db=%.16e",
                             set->band_drop_db);
            } else {
                r.id[2][0] = '\0';
                r.function_type = EMA_UFF_FN_COHERENCE;
                r.ordinate_type = EMA_UFF_REAL_DOUBLE;
                r.y = set->coherence + i * set->n_freq;
                frf_axes(set->type, r.axis);
                memset(&r.axis[1], 0, 2 * sizeof r.axis[1]);
                ema_strlcpy(r.axis[1].label, "Coherence", sizeof r.axis[1].label);
                snprintf(r.id[0], sizeof r.id[0], "coherence node %d dir %d / node %d dir %d",
                         r.resp_node, r.resp_dir, r.ref_node, r.ref_dir);
                r.id[3][0] = '\0';
            }
            put_58(&t, &r);
        }
    }
    return text_close(&t, &of, err);
}

/* ---- mode sets ------------------------------------------------------------------------------ */

ema_status ema_uff_write_modes(const char *path, const ema_mode_set *set, ema_error *err)
{
    if (!set || set->n_dof < 1 || !set->dof_node || !set->dof_dir ||
        (set->n_modes && !set->modes))
        return ema_fail(err, EMA_EINVAL, "%s: empty mode set", path ? path : "");
    if (set->n_modes == 0)
        return ema_fail(err, EMA_EINVAL, "%s: mode set without modes", path);
    /* values per node: 1 (all scalar), 3 (translations), 6 (with rotations) */
    int any_scalar = 0, any_dir = 0, any_rot = 0;
    for (size_t j = 0; j < set->n_dof; j++) {
        int d = abs(set->dof_dir[j]);
        if (d > 6)
            return ema_fail(err, EMA_EINVAL, "%s: DOF %zu: direction code %d: expected -6 to 6",
                            path, j + 1, set->dof_dir[j]);
        any_scalar |= d == 0;
        any_dir |= d != 0;
        any_rot |= d > 3;
    }
    if (any_scalar && any_dir)
        return ema_fail(err, EMA_EINVAL, "%s: scalar and directional DOFs mixed: dataset 55 holds "
                        "one kind", path);
    int ndv = any_scalar ? 1 : any_rot ? 6 : 3;
    /* nodes in order of first appearance, and the slot of each DOF */
    int *nodes = ema_calloc(set->n_dof, sizeof *nodes);
    size_t *slot = ema_calloc(set->n_dof, sizeof *slot);
    if (!nodes || !slot) {
        free(nodes);
        free(slot);
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    }
    size_t n_nodes = 0;
    ema_status st = EMA_OK;
    for (size_t j = 0; j < set->n_dof && !st; j++) {
        size_t k = 0;
        while (k < n_nodes && nodes[k] != set->dof_node[j])
            k++;
        if (k == n_nodes)
            nodes[n_nodes++] = set->dof_node[j];
        int d = abs(set->dof_dir[j]);
        slot[j] = k * (size_t)ndv + (size_t)(d ? d - 1 : 0);
        for (size_t i = 0; i < j; i++)
            if (slot[i] == slot[j])
                st = ema_fail(err, EMA_EINVAL, "%s: DOFs %zu and %zu are the same node and "
                              "direction", path, i + 1, j + 1);
    }
    for (size_t m = 0; m < set->n_modes && !st; m++) {
        const ema_mode *md = &set->modes[m];
        if (!(md->frequency_hz > 0) || !isfinite(md->frequency_hz) ||
            !(fabs(md->damping_ratio) < 1))
            st = ema_fail(err, EMA_EINVAL, "%s: mode %zu: %g Hz, damping ratio %g: expected "
                          "frequency > 0 and |damping ratio| < 1", path, m + 1, md->frequency_hz,
                          md->damping_ratio);
        for (size_t j = 0; j < set->n_dof && !st; j++)
            if (!md->shape || !isfinite(creal(md->shape[j])) || !isfinite(cimag(md->shape[j])))
                st = ema_fail(err, EMA_EINVAL, "%s: mode %zu, DOF %zu: shape value is NaN or Inf",
                              path, m + 1, j + 1);
    }
    double complex *vals = st ? NULL : ema_calloc(n_nodes * (size_t)ndv, sizeof *vals);
    if (!st && !vals)
        st = ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    ema_outfile of;
    if (!st)
        st = ema_outfile_open(&of, path, err);
    if (st) {
        free(nodes);
        free(slot);
        free(vals);
        return st;
    }
    int unity_a = strcmp(set->scaling, "unity-modal-a") == 0;
    FILE *fp = of.fp;
    for (size_t m = 0; m < set->n_modes; m++) {
        const ema_mode *md = &set->modes[m];
        double w = 2.0 * M_PI * md->frequency_hz, z = md->damping_ratio;
        double complex lambda = -z * w + I * w * sqrt(1.0 - z * z);
        double complex a = unity_a ? 1.0 : 0.0, b = -lambda * a;
        char s[96];
        fprintf(fp, "%6d\n%6d\n", -1, 55);
        fprintf(fp, "mode %d\n", md->index);
        fprintf(fp, "ema frequency_hz=%.16e damping_ratio=%.16e\n", md->frequency_hz, z);
        fprintf(fp, "NONE\n");
        snprintf(s, sizeof s, "ema method=%s scaling=%s frf_type=%s", set->method, set->scaling,
                 set->frf_type);
        char c[96];
        clean(c, 80, s);
        fprintf(fp, "%s\nNONE\n", c);
        fprintf(fp, "%10d%10d%10d%10d%10d%10d\n", 1, 3, ndv == 1 ? 1 : ndv == 3 ? 2 : 3, 8, 5,
                ndv);
        fprintf(fp, "%10d%10d%10d%10d\n", 2, 6, 1, md->index);
        fprintf(fp, "%13.5E%13.5E%13.5E%13.5E%13.5E%13.5E\n", creal(lambda), cimag(lambda),
                creal(a), cimag(a), creal(b), cimag(b));
        memset(vals, 0, n_nodes * (size_t)ndv * sizeof *vals);
        for (size_t j = 0; j < set->n_dof; j++)
            vals[slot[j]] = set->dof_dir[j] < 0 ? -md->shape[j] : md->shape[j];
        for (size_t k = 0; k < n_nodes; k++) {
            fprintf(fp, "%10d\n", nodes[k]);
            for (int d = 0; d < ndv; d++) {
                double complex v = vals[k * (size_t)ndv + (size_t)d];
                fprintf(fp, "%13.5E%13.5E", creal(v), cimag(v));
                if (d % 3 == 2 || d + 1 == ndv)
                    fputc('\n', fp);
            }
        }
        fprintf(fp, "%6d\n", -1);
    }
    free(nodes);
    free(slot);
    free(vals);
    st = ema_outfile_commit(&of, err);
    if (st)
        ema_outfile_abort(&of);
    return st;
}

/* ---- FRF sets from datasets 58 --------------------------------------------------------------------------- */

/* FRF type from the ordinate numerator (record 9): the specific data type, else the unit label. */
static int frf_type_of(const ema_uff_58 *r, ema_frf_type *type)
{
    switch (r->axis[1].data_type) {
    case 12: *type = EMA_FRF_ACCELERANCE; return 0;
    case 11: *type = EMA_FRF_MOBILITY; return 0;
    case 8: *type = EMA_FRF_RECEPTANCE; return 0;
    default: break;
    }
    const char *u = r->axis[1].units;
    const char *ms = strstr(u, "m/s");
    if (ms) {
        unsigned char c = (unsigned char)ms[3];
        *type = (c == '^' || c == '2' || c == 0xb2 || c == 0xc2 || c == '*')
                    ? EMA_FRF_ACCELERANCE : EMA_FRF_MOBILITY;
        return 0;
    }
    if (strcmp(u, "m") == 0 || strcmp(u, "m/N") == 0) {
        *type = EMA_FRF_RECEPTANCE;
        return 0;
    }
    *type = EMA_FRF_ACCELERANCE;
    return -1;
}

static int same_axis(const ema_uff_58 *a, const ema_uff_58 *b)
{
    return a->even && b->even && a->n == b->n && fabs(a->dx - b->dx) <= 1e-9 * fabs(a->dx) &&
           fabs(a->x0 - b->x0) <= 1e-9 * fabs(a->dx);
}

ema_status ema_uff_frf_set_from_file(const char *name, const ema_uff_file *f, ema_frf_set **out,
                                     ema_error *err)
{
    *out = NULL;
    if (!name)
        name = "(memory)";
    size_t n_frf = 0, first = 0, first_no = 0;
    for (size_t i = 0; i < f->n_58; i++)
        if (f->d58[i].function_type == EMA_UFF_FN_FRF && !n_frf++)
            first = i;
    if (n_frf == 0)
        return ema_fail(err, EMA_ENODATA, "%s: no FRF (dataset 58 with function type 4) in the "
                        "file", name);
    first_no = first + 1;
    const ema_uff_58 *r0 = &f->d58[first];
    if (!r0->even)
        return ema_fail(err, EMA_EDIM, "%s: dataset 58 #%zu: uneven abscissa; an FRF set needs "
                        "an evenly spaced frequency axis", name, first_no);
    if (!(r0->dx > 0) || !(r0->x0 >= 0))
        return ema_fail(err, EMA_EFORMAT, "%s: dataset 58 #%zu: frequency axis starts at %g Hz "
                        "with spacing %g Hz: expected start >= 0 and spacing > 0", name,
                        first_no, r0->x0, r0->dx);
    ema_frf_type type0;
    frf_type_of(r0, &type0);
    double tau = NAN;
    /* coherence matching, checked before allocating */
    size_t *coh = ema_calloc(n_frf, sizeof *coh);
    unsigned char *used = ema_calloc(f->n_58 ? f->n_58 : 1, 1);
    if (!coh || !used) {
        free(coh);
        free(used);
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", name);
    }
    size_t k = 0, n_coh = 0;
    ema_status st = EMA_OK;
    for (size_t i = 0; i < f->n_58 && !st; i++) {
        const ema_uff_58 *r = &f->d58[i];
        if (r->function_type != EMA_UFF_FN_FRF)
            continue;
        if (!same_axis(r0, r)) {
            st = ema_fail(err, EMA_EDIM, "%s: dataset 58 #%zu: frequency axis (%zu %s lines from "
                          "%g Hz, %g Hz apart) differs from that of dataset 58 #%zu (%zu lines "
                          "from %g Hz, %g Hz apart)", name, i + 1, r->n,
                          r->even ? "even" : "uneven", r->x0, r->dx, first_no, r0->n, r0->x0,
                          r0->dx);
            break;
        }
        ema_frf_type ty;
        frf_type_of(r, &ty);
        if (ty != type0) {
            st = ema_fail(err, EMA_EFORMAT, "%s: dataset 58 #%zu: FRF of %s, dataset 58 #%zu "
                          "of %s: one set holds one FRF type", name, i + 1, ema_frf_type_name(ty),
                          first_no, ema_frf_type_name(type0));
            break;
        }
        if (!isnan(r->exp_window_tau_s)) {
            if (!isnan(tau) && tau != r->exp_window_tau_s) {
                st = ema_fail(err, EMA_EFORMAT, "%s: dataset 58 #%zu: exp_window_tau_s=%g differs "
                              "from %g of an earlier FRF", name, i + 1, r->exp_window_tau_s, tau);
                break;
            }
            if (!(r->exp_window_tau_s >= 0) || !isfinite(r->exp_window_tau_s)) {
                st = ema_fail(err, EMA_EFORMAT, "%s: dataset 58 #%zu: exp_window_tau_s=%g: "
                              "expected >= 0", name, i + 1, r->exp_window_tau_s);
                break;
            }
            tau = r->exp_window_tau_s;
        }
        coh[k] = SIZE_MAX;
        for (size_t j = 0; j < f->n_58; j++) {
            const ema_uff_58 *c = &f->d58[j];
            if (c->function_type != EMA_UFF_FN_COHERENCE || used[j] ||
                c->resp_node != r->resp_node || c->resp_dir != r->resp_dir ||
                c->ref_node != r->ref_node || c->ref_dir != r->ref_dir)
                continue;
            if (!same_axis(r0, c)) {
                st = ema_fail(err, EMA_EDIM, "%s: dataset 58 #%zu: coherence axis (%zu lines "
                              "from %g Hz, %g Hz apart) differs from the FRF axis of dataset 58 "
                              "#%zu", name, j + 1, c->n, c->x0, c->dx, first_no);
                break;
            }
            used[j] = 1;
            coh[k] = j;
            n_coh++;
            break;
        }
        k++;
    }
    ema_frf_set *s = NULL;
    if (!st)
        st = ema_frf_set_alloc(&s, r0->n, n_frf, n_coh == n_frf, err);
    if (!st) {
        s->f0_hz = r0->x0;
        s->df_hz = r0->dx;
        s->type = type0;
        s->exp_window_tau_s = isnan(tau) ? 0.0 : tau;
        if (f->n_warnings > 1)
            snprintf(s->warning, sizeof s->warning, "%s (and %zu more datasets alike)", f->warning,
                     f->n_warnings - 1);
        else
            ema_strlcpy(s->warning, f->warning, sizeof s->warning);
        k = 0;
        for (size_t i = 0; i < f->n_58; i++) {
            const ema_uff_58 *r = &f->d58[i];
            if (r->function_type != EMA_UFF_FN_FRF)
                continue;
            int cplx = r->ordinate_type >= 5;
            double complex *h = s->h + k * s->n_freq;
            for (size_t l = 0; l < s->n_freq; l++)
                h[l] = cplx ? r->y[2 * l] + I * r->y[2 * l + 1] : r->y[l];
            s->resp_node[k] = r->resp_node;
            s->resp_dir[k] = r->resp_dir;
            s->ref_node[k] = r->ref_node;
            s->ref_dir[k] = r->ref_dir;
            if (s->coherence) {
                const ema_uff_58 *c = &f->d58[coh[k]];
                int cc = c->ordinate_type >= 5;
                for (size_t l = 0; l < s->n_freq; l++)
                    s->coherence[k * s->n_freq + l] = c->y[cc ? 2 * l : l];
            }
            k++;
        }
    }
    free(coh);
    free(used);
    if (st) {
        ema_frf_set_free(s);
        return st;
    }
    *out = s;
    return EMA_OK;
}

ema_status ema_uff_read_frf_set(const char *path, ema_frf_set **out, ema_error *err)
{
    *out = NULL;
    ema_uff_file *f = NULL;
    ema_status st = ema_uff_read(path, &f, err);
    if (st)
        return st;
    st = ema_uff_frf_set_from_file(path, f, out, err);
    ema_uff_file_free(f);
    return st;
}

/* ---- mode sets from datasets 55 -------------------------------------------------------------------------- */

ema_status ema_uff_mode_set_from_file(const char *name, const ema_uff_file *f, ema_mode_set **out,
                                      ema_error *err)
{
    *out = NULL;
    if (!name)
        name = "(memory)";
    if (f->n_55 == 0)
        return ema_fail(err, EMA_ENODATA, "%s: no mode shape (dataset 55) in the file", name);
    const ema_uff_55 *d0 = &f->d55[0];
    size_t ndv = (size_t)d0->n_per_node, nslot = d0->n_nodes * ndv;
    if (nslot == 0)
        return ema_fail(err, EMA_ENODATA, "%s: dataset 55 #1 has no node", name);
    for (size_t m = 0; m < f->n_55; m++) {
        const ema_uff_55 *d = &f->d55[m];
        if ((size_t)d->n_per_node != ndv || d->n_nodes != d0->n_nodes ||
            memcmp(d->node, d0->node, d0->n_nodes * sizeof *d->node) != 0)
            return ema_fail(err, EMA_EDIM, "%s: dataset 55 #%zu: nodes or values per node (%zu "
                            "nodes x %d) differ from dataset 55 #1 (%zu x %zu)", name, m + 1,
                            d->n_nodes, d->n_per_node, d0->n_nodes, ndv);
        if (!isfinite(d->frequency_hz))
            return ema_fail(err, EMA_EFORMAT, "%s: dataset 55 #%zu: analysis type %d gives no "
                            "frequency", name, m + 1, d->analysis_type);
    }
    unsigned char *keep = ema_calloc(nslot, 1);
    if (!keep)
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", name);
    size_t n_dof = 0;
    for (size_t k = 0; k < nslot; k++) {
        for (size_t m = 0; m < f->n_55 && !keep[k]; m++) {
            const ema_uff_55 *d = &f->d55[m];
            keep[k] = d->data_type == 5 ? (d->values[2 * k] != 0 || d->values[2 * k + 1] != 0)
                                        : d->values[k] != 0;
        }
        n_dof += keep[k];
    }
    if (n_dof == 0) {
        free(keep);
        return ema_fail(err, EMA_ENODATA, "%s: every mode shape value is zero", name);
    }
    ema_mode_set *s = NULL;
    ema_status st = ema_mode_set_alloc(&s, f->n_55, n_dof, err);
    if (st) {
        free(keep);
        return st;
    }
    ema_strlcpy(s->method, "uff", sizeof s->method);
    size_t j = 0;
    for (size_t k = 0; k < nslot; k++)
        if (keep[k]) {
            s->dof_node[j] = d0->node[k / ndv];
            s->dof_dir[j] = ndv == 1 ? EMA_DIR_SCALAR : (int)(k % ndv) + 1;
            j++;
        }
    for (size_t m = 0; m < f->n_55; m++) {
        const ema_uff_55 *d = &f->d55[m];
        ema_mode *md = &s->modes[m];
        md->frequency_hz = d->frequency_hz;
        md->damping_ratio = d->damping_ratio;
        j = 0;
        for (size_t k = 0; k < nslot; k++)
            if (keep[k])
                md->shape[j++] = d->data_type == 5 ? d->values[2 * k] + I * d->values[2 * k + 1]
                                                   : d->values[k];
    }
    free(keep);
    *out = s;
    return EMA_OK;
}

ema_status ema_uff_read_modes(const char *path, ema_mode_set **out, ema_error *err)
{
    *out = NULL;
    ema_uff_file *f = NULL;
    ema_status st = ema_uff_read(path, &f, err);
    if (st)
        return st;
    st = ema_uff_mode_set_from_file(path, f, out, err);
    ema_uff_file_free(f);
    return st;
}
