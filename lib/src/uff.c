/* Universal File Format reader: datasets 58 and 58b (functions at nodal DOFs), 55 (data at
 * nodes), 15 and 2411 (nodes); every other dataset is skipped with a note. The whole file is held
 * in memory and parsed line by line; numbers are read from the fixed-width columns the format
 * defines, with blank-separated fields accepted as a fallback. No size a header declares is
 * allocated before it has been checked against the bytes actually present. */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ema/uff.h"
#include "internal.h"

/* ---- lines ---------------------------------------------------------------------------------- */

typedef struct cursor {
    const unsigned char *buf;
    size_t len;
    size_t pos;   /* next byte to read */
    size_t line;  /* number of the line last returned, 1-based */
} cursor;

typedef struct text {
    const char *s;
    size_t n;
} text;

/* Next line without its LF (and CR before it); 0 at the end of the data. */
static int next_line(cursor *c, text *t)
{
    if (c->pos >= c->len)
        return 0;
    const unsigned char *p = c->buf + c->pos;
    size_t rest = c->len - c->pos;
    const unsigned char *nl = memchr(p, '\n', rest);
    size_t n = nl ? (size_t)(nl - p) : rest;
    c->pos += nl ? n + 1 : n;
    c->line++;
    if (n && p[n - 1] == '\r')
        n--;
    t->s = (const char *)p;
    t->n = n;
    return 1;
}

static int is_blank_char(char ch)
{
    return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\f' || ch == '\v';
}

static text trim(text t)
{
    while (t.n && is_blank_char(t.s[0]))
        t.s++, t.n--;
    while (t.n && is_blank_char(t.s[t.n - 1]))
        t.n--;
    return t;
}

static int is_blank(text t)
{
    return trim(t).n == 0;
}

/* The "    -1" line that opens and closes every dataset. */
static int is_delim(text t)
{
    t = trim(t);
    return t.n == 2 && t.s[0] == '-' && t.s[1] == '1';
}

/* Columns [start, start + width) of a line, clipped to its length. */
static text field(text t, size_t start, size_t width)
{
    text f = {t.s, 0};
    if (start >= t.n)
        return f;
    f.s = t.s + start;
    f.n = t.n - start < width ? t.n - start : width;
    return f;
}

/* Copy text into a C string: control bytes become blanks, trailing blanks go, UTF-8 and other
 * bytes stay. trim_lead also removes leading blanks. */
static void copy_text(char *dst, size_t cap, text t, int trim_lead)
{
    if (trim_lead)
        t = trim(t);
    while (t.n && is_blank_char(t.s[t.n - 1]))
        t.n--;
    size_t k = 0;
    for (size_t i = 0; i < t.n && k + 1 < cap; i++) {
        unsigned char ch = (unsigned char)t.s[i];
        dst[k++] = (ch < 0x20 || ch == 0x7f) ? ' ' : (char)ch;
    }
    dst[k] = '\0';
}

/* Printable excerpt of a field for messages. */
static void show(char *out, size_t cap, text t)
{
    t = trim(t);
    size_t k = 0;
    for (size_t i = 0; i < t.n && k + 4 < cap; i++) {
        unsigned char ch = (unsigned char)t.s[i];
        out[k++] = (ch < 0x20 || ch >= 0x7f) ? '?' : (char)ch;
    }
    if (k < t.n && k + 4 <= cap)
        out[k++] = '.', out[k++] = '.', out[k++] = '.';
    out[k] = '\0';
}

/* ---- numbers -------------------------------------------------------------------------------- */

enum { NUM_OK = 0, NUM_EMPTY = -1, NUM_BAD = -2, NUM_RANGE = -3 };

static int is_digit(char ch)
{
    return ch >= '0' && ch <= '9';
}

/* A Fortran real: optional sign, digits with an optional point, optional exponent written E, D
 * (either case) or as a bare sign ("1.234-105"); blanks around it. */
static int parse_real(text t, double *out)
{
    t = trim(t);
    if (t.n == 0)
        return NUM_EMPTY;
    if (t.n > 64)
        return NUM_BAD;
    char buf[72];
    size_t i = 0, k = 0, digits = 0;
    if (t.s[i] == '+' || t.s[i] == '-')
        buf[k++] = t.s[i++];
    while (i < t.n && is_digit(t.s[i]))
        buf[k++] = t.s[i++], digits++;
    if (i < t.n && t.s[i] == '.') {
        buf[k++] = t.s[i++];
        while (i < t.n && is_digit(t.s[i]))
            buf[k++] = t.s[i++], digits++;
    }
    if (digits == 0)
        return NUM_BAD;
    if (i < t.n) {
        char e = t.s[i];
        if (e == 'E' || e == 'e' || e == 'D' || e == 'd')
            i++;
        else if (e != '+' && e != '-')
            return NUM_BAD;
        buf[k++] = 'e';
        if (i < t.n && (t.s[i] == '+' || t.s[i] == '-'))
            buf[k++] = t.s[i++];
        size_t ed = 0;
        while (i < t.n && is_digit(t.s[i]))
            buf[k++] = t.s[i++], ed++;
        if (ed == 0 || i != t.n)
            return NUM_BAD;
    }
    buf[k] = '\0';
    errno = 0;
    char *end;
    double v = strtod(buf, &end);
    if (end != buf + k)
        return NUM_BAD;
    if ((errno == ERANGE && fabs(v) > 1.0) || !isfinite(v))
        return NUM_RANGE;
    *out = v;
    return NUM_OK;
}

/* An integer field; blanks only = 0 as Fortran reads it (NUM_EMPTY reported, *out = 0). */
static int parse_int(text t, long long *out)
{
    t = trim(t);
    *out = 0;
    if (t.n == 0)
        return NUM_EMPTY;
    size_t i = 0;
    int neg = 0;
    if (t.s[0] == '+' || t.s[0] == '-')
        neg = t.s[0] == '-', i++;
    if (i == t.n || t.n - i > 18)
        return t.n - i > 18 ? NUM_RANGE : NUM_BAD;
    long long v = 0;
    for (; i < t.n; i++) {
        if (!is_digit(t.s[i]))
            return NUM_BAD;
        v = v * 10 + (t.s[i] - '0');
    }
    *out = neg ? -v : v;
    return NUM_OK;
}

/* ---- parser state and messages ------------------------------------------------------------- */

typedef struct parser {
    const char *name;
    cursor c;
    ema_error *err;
    int ds;          /* dataset being read (0 between datasets) */
    size_t ds_index; /* its ordinal among the datasets of that number, 1-based */
    size_t n58, n55, n15, n2411;
    ema_uff_file *f;
    size_t cap58, cap55, capnodes, capskip;
} parser;

static ema_status fail_at(parser *p, size_t line, const char *fmt, ...) EMA_PRINTF(3, 4);

static ema_status fail_at(parser *p, size_t line, const char *fmt, ...)
{
    char msg[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (p->ds)
        return ema_fail(p->err, EMA_EFORMAT, "%s: dataset %d #%zu, line %zu: %s", p->name, p->ds,
                        p->ds_index, line, msg);
    return ema_fail(p->err, EMA_EFORMAT, "%s: line %zu: %s", p->name, line, msg);
}

/* Something the reader tolerated (the data resolved it): counted, the first one kept as text
 * ("dataset 58 #1, line 2: ..."), so that a tool can say it once. */
static void note_warning(parser *p, size_t line, const char *fmt, ...) EMA_PRINTF(3, 4);

static void note_warning(parser *p, size_t line, const char *fmt, ...)
{
    if (p->f->n_warnings++ > 0)
        return;
    char msg[300];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    snprintf(p->f->warning, sizeof p->f->warning, "dataset %d #%zu, line %zu: %s", p->ds,
             p->ds_index, line, msg);
}

static ema_status no_memory(parser *p)
{
    return ema_fail(p->err, EMA_ENOMEM, "%s: dataset %d #%zu: out of memory", p->name, p->ds,
                    p->ds_index);
}

/* Grow *arr (of *cap elements of size sz) to hold at least need elements. */
static int grow(void **arr, size_t *cap, size_t need, size_t sz)
{
    if (need <= *cap)
        return 0;
    size_t nc = *cap ? *cap : 8;
    while (nc < need) {
        if (nc > SIZE_MAX / 2 / sz)
            return -1;
        nc *= 2;
    }
    void *q = realloc(*arr, nc * sz);
    if (!q)
        return -1;
    memset((char *)q + *cap * sz, 0, (nc - *cap) * sz);
    *arr = q;
    *cap = nc;
    return 0;
}

/* ---- header records ------------------------------------------------------------------------- */

/* Parse a record of numeric fields: widths[i] columns each, types[i] 'i' (integer) or 'r' (real).
 * The fixed columns are tried first (blank fields read as 0); if they do not parse, blank-separated
 * fields are accepted when there are between min_fields and nf of them. */
static ema_status numeric_record(parser *p, text t, const char *rec, const int *widths,
                                 const char *types, int nf, int min_fields, double *v)
{
    size_t pos = 0;
    int bad = -1, bad_rc = 0;
    size_t bad_pos = 0;
    for (int i = 0; i < nf; i++) {
        text f = field(t, pos, (size_t)widths[i]);
        int rc;
        if (types[i] == 'i') {
            long long x;
            rc = parse_int(f, &x);
            v[i] = (double)x;
        } else {
            rc = parse_real(f, &v[i]);
            if (rc == NUM_EMPTY)
                v[i] = 0.0;
        }
        if (rc < NUM_EMPTY && bad < 0)
            bad = i, bad_rc = rc, bad_pos = pos;
        pos += (size_t)widths[i];
    }
    if (bad < 0 && !is_blank(field(t, pos, SIZE_MAX)))
        bad = nf; /* something after the last integer field: try the blank-separated reading */
    if (bad < 0)
        return EMA_OK;
    /* blank-separated fields */
    int nt = 0, ok = 1;
    size_t i = 0;
    while (i < t.n && ok) {
        while (i < t.n && is_blank_char(t.s[i]))
            i++;
        if (i >= t.n)
            break;
        size_t j = i;
        while (j < t.n && !is_blank_char(t.s[j]))
            j++;
        text tok = {t.s + i, j - i};
        if (nt >= nf) {
            ok = 0;
            break;
        }
        if (types[nt] == 'i') {
            long long x;
            ok = parse_int(tok, &x) == NUM_OK;
            v[nt] = (double)x;
        } else {
            ok = parse_real(tok, &v[nt]) == NUM_OK;
        }
        nt++;
        i = j;
    }
    if (ok && nt >= min_fields) {
        for (int k = nt; k < nf; k++)
            v[k] = 0.0;
        return EMA_OK;
    }
    if (bad >= nf)
        return fail_at(p, p->c.line, "%s: unexpected text after %d fields", rec, nf);
    char ex[40];
    show(ex, sizeof ex, field(t, bad_pos, (size_t)widths[bad]));
    return fail_at(p, p->c.line, "%s field %d (columns %zu-%zu) '%s': %s", rec, bad + 1,
                   bad_pos + 1, bad_pos + (size_t)widths[bad],
                   ex, bad_rc == NUM_RANGE ? "number out of range"
                       : types[bad] == 'i' ? "expected an integer" : "expected a real number");
}

/* Integer fields, fixed columns only (records that also hold text). */
static ema_status int_fields(parser *p, text t, const char *rec, const size_t *starts,
                             const int *widths, int nf, long long *v)
{
    for (int i = 0; i < nf; i++) {
        text f = field(t, starts[i], (size_t)widths[i]);
        int rc = parse_int(f, &v[i]);
        if (rc < NUM_EMPTY) {
            char ex[40];
            show(ex, sizeof ex, f);
            return fail_at(p, p->c.line, "%s field %d (columns %zu-%zu) '%s': expected an integer",
                           rec, i + 1, starts[i] + 1, starts[i] + (size_t)widths[i], ex);
        }
    }
    return EMA_OK;
}

static ema_status need_line(parser *p, text *t, const char *what)
{
    if (!next_line(&p->c, t))
        return fail_at(p, p->c.line, "file ends before %s", what);
    if (is_delim(*t))
        return fail_at(p, p->c.line, "dataset ends ('-1') where %s was expected", what);
    return EMA_OK;
}

static ema_status read_id_lines(parser *p, char id[5][81])
{
    for (int k = 0; k < 5; k++) {
        text t;
        char what[32];
        snprintf(what, sizeof what, "record %d (ID line %d)", k + 1, k + 1);
        ema_status st = need_line(p, &t, what);
        if (st)
            return st;
        copy_text(id[k], 81, t, 0);
    }
    return EMA_OK;
}

/* Value of `key=` in an ID line of the form "ema key=value key=value ...": 1 found, 0 absent,
 * -1 present but not a number. */
static int ema_key(const char *line, const char *key, double *v)
{
    if (strncmp(line, "ema ", 4) != 0)
        return 0;
    size_t kl = strlen(key);
    const char *s = line + 4;
    while (*s) {
        while (*s == ' ')
            s++;
        const char *e = s;
        while (*e && *e != ' ')
            e++;
        if ((size_t)(e - s) > kl && strncmp(s, key, kl) == 0 && s[kl] == '=') {
            text val = {s + kl + 1, (size_t)(e - s) - kl - 1};
            return parse_real(val, v) == NUM_OK ? 1 : -1;
        }
        s = e;
    }
    return 0;
}

/* Look a key up in the five ID lines; errors name the record. */
static ema_status id_key(parser *p, char id[5][81], size_t first_line, const char *key, double *v,
                         int *found)
{
    *found = 0;
    for (int k = 0; k < 5; k++) {
        int rc = ema_key(id[k], key, v);
        if (rc < 0)
            return fail_at(p, first_line + (size_t)k, "record %d: ema %s= is not a number", k + 1,
                           key);
        if (rc > 0) {
            *found = 1;
            return EMA_OK;
        }
    }
    return EMA_OK;
}

/* ---- data values ---------------------------------------------------------------------------- */

/* Numbers of one data line into out[0..room): fixed-width fields pat[0..np) repeated along the
 * line, else blank-separated fields. Returns the count (which may exceed room: nothing is stored
 * past room), or -1 with the bad field in *bad. */
static long line_values(text t, const int *pat, int np, double *out, size_t room, text *bad,
                        size_t *bad_col, int *bad_rc)
{
    size_t pos = 0, cnt = 0;
    int fi = 0, fixed_ok = 1;
    while (pos < t.n) {
        size_t w = (size_t)pat[fi % np];
        text f = field(t, pos, w);
        double x;
        int rc = parse_real(f, &x);
        if (rc == NUM_EMPTY) {
            if (!is_blank(field(t, pos, SIZE_MAX))) {
                fixed_ok = 0, *bad = f, *bad_col = pos, *bad_rc = NUM_BAD;
            }
            break;
        }
        if (rc != NUM_OK) {
            fixed_ok = 0, *bad = f, *bad_col = pos, *bad_rc = rc;
            break;
        }
        if (cnt < room)
            out[cnt] = x;
        cnt++;
        pos += w;
        fi++;
    }
    if (fixed_ok)
        return (long)cnt;
    cnt = 0;
    size_t i = 0;
    while (i < t.n) {
        while (i < t.n && is_blank_char(t.s[i]))
            i++;
        if (i >= t.n)
            break;
        size_t j = i;
        while (j < t.n && !is_blank_char(t.s[j]))
            j++;
        text tok = {t.s + i, j - i};
        double x;
        if (parse_real(tok, &x) != NUM_OK)
            return -1; /* report the fixed-column field */
        if (cnt < room)
            out[cnt] = x;
        cnt++;
        i = j;
    }
    return (long)cnt;
}

/* Read exactly total numbers from the following lines. */
static ema_status read_values(parser *p, double *v, size_t total, const int *pat, int np,
                              const char *what)
{
    size_t got = 0;
    while (got < total) {
        text t;
        if (!next_line(&p->c, &t))
            return fail_at(p, p->c.line, "file ends in %s after %zu of %zu values", what, got,
                           total);
        if (is_delim(t))
            return fail_at(p, p->c.line, "%s ends after %zu of %zu values", what, got, total);
        if (is_blank(t))
            return fail_at(p, p->c.line, "blank line in %s after %zu of %zu values", what, got,
                           total);
        text bad = {0};
        size_t col = 0;
        int rc = 0;
        long k = line_values(t, pat, np, v + got, total - got, &bad, &col, &rc);
        if (k < 0) {
            char ex[40];
            show(ex, sizeof ex, bad);
            return fail_at(p, p->c.line, "%s: field '%s' at columns %zu-%zu: %s", what, ex,
                           col + 1, col + bad.n,
                           rc == NUM_RANGE ? "number out of range" : "expected a real number");
        }
        if ((size_t)k > total - got)
            return fail_at(p, p->c.line, "%s: %zu values where %zu were declared", what,
                           got + (size_t)k, total);
        got += (size_t)k;
    }
    return EMA_OK;
}

/* After the data: blank lines, then the closing "-1". */
static ema_status expect_end(parser *p, const char *after)
{
    text t;
    while (next_line(&p->c, &t)) {
        if (is_delim(t))
            return EMA_OK;
        if (!is_blank(t))
            return fail_at(p, p->c.line, "expected '    -1' closing the dataset after %s", after);
    }
    return fail_at(p, p->c.line, "file ends without the '    -1' closing the dataset");
}

/* ---- dataset 58 / 58b ----------------------------------------------------------------------- */

/* Whether the dataset closes exactly at byte q: at most one line end there, then the line
 * '    -1' (as written, to the column) and a line end or the end of the file. Strict, so that
 * bytes of values are never taken for the blanks of the closing line. */
static int closes_at(const parser *p, size_t q)
{
    const unsigned char *b = p->c.buf;
    size_t n = p->c.len;
    if (q > n)
        return 0;
    if (q < n && b[q] == '\n')
        q += 1;
    else if (q + 1 < n && b[q] == '\r' && b[q + 1] == '\n')
        q += 2;
    if (n - q < 6 || memcmp(b + q, "    -1", 6) != 0)
        return 0;
    q += 6;
    return q == n || b[q] == '\n' || b[q] == '\r';
}

static double get_f32(const unsigned char *b, int big)
{
    uint32_t u = big ? ((uint32_t)b[0] << 24 | (uint32_t)b[1] << 16 | (uint32_t)b[2] << 8 | b[3])
                     : ((uint32_t)b[3] << 24 | (uint32_t)b[2] << 16 | (uint32_t)b[1] << 8 | b[0]);
    float f;
    memcpy(&f, &u, sizeof f);
    return (double)f;
}

static double get_f64(const unsigned char *b, int big)
{
    uint64_t u = 0;
    for (int i = 0; i < 8; i++)
        u = u << 8 | b[big ? i : 7 - i];
    double d;
    memcpy(&d, &u, sizeof d);
    return d;
}

static int close_to(double a, double b, double rtol)
{
    return fabs(a - b) <= rtol * fabs(a) + 1e-300;
}

static ema_status read_58(parser *p, text head, const char *after_num)
{
    ema_uff_58 r;
    memset(&r, 0, sizeof r);
    r.exp_window_tau_s = NAN;
    size_t head_line = p->c.line;
    double bh[10] = {0};
    ema_status st;
    if (*after_num == 'b' || *after_num == 'B') {
        static const int w[] = {6, 1, 6, 6, 12, 12, 6, 6, 12, 12};
        /* the 'b' column is text: parse the fields after it */
        text rest = {after_num + 1, head.n - (size_t)(after_num + 1 - head.s)};
        st = numeric_record(p, rest, "58b header", w + 2, "iiiiiiii", 8, 4, bh + 2);
        if (st)
            return st;
        r.binary = 1;
        if (bh[2] != 1 && bh[2] != 2)
            return fail_at(p, head_line, "58b byte ordering %.0f: expected 1 (little endian) or 2 "
                           "(big endian)", bh[2]);
        if (bh[3] != 2 && bh[3] != 0)
            return fail_at(p, head_line, "58b floating-point format %.0f: only 2 (IEEE 754) is "
                           "supported", bh[3]);
        if (bh[4] != 11)
            return fail_at(p, head_line, "58b header declares %.0f ASCII lines: expected 11",
                           bh[4]);
        if (bh[5] < 0)
            return fail_at(p, head_line, "58b byte count %.0f: expected >= 0", bh[5]);
        r.big_endian = bh[2] == 2;
    }
    size_t id_line = p->c.line + 1;
    if ((st = read_id_lines(p, r.id)))
        return st;

    /* record 6 */
    text t;
    if ((st = need_line(p, &t, "record 6")))
        return st;
    {
        static const size_t s6[] = {0, 5, 15, 20, 41, 51, 66, 76};
        static const int w6[] = {5, 10, 5, 10, 10, 4, 10, 4};
        long long v[8];
        if ((st = int_fields(p, t, "record 6", s6, w6, 8, v)))
            return st;
        for (int i = 0; i < 8; i++)
            if (v[i] < INT32_MIN || v[i] > INT32_MAX)
                return fail_at(p, p->c.line, "record 6 field %d = %lld: out of range", i + 1,
                               v[i]);
        r.function_type = (int)v[0];
        r.function_id = (int)v[1];
        r.version = (int)v[2];
        r.load_case = (int)v[3];
        r.resp_node = (int)v[4];
        r.resp_dir = (int)v[5];
        r.ref_node = (int)v[6];
        r.ref_dir = (int)v[7];
        copy_text(r.resp_entity, sizeof r.resp_entity, field(t, 31, 10), 1);
        copy_text(r.ref_entity, sizeof r.ref_entity, field(t, 56, 10), 1);
    }

    /* record 7 */
    if ((st = need_line(p, &t, "record 7")))
        return st;
    size_t rec7_line = p->c.line;
    {
        static const int w7[] = {10, 10, 10, 13, 13, 13};
        double v[6];
        if ((st = numeric_record(p, t, "record 7", w7, "iiirrr", 6, 3, v)))
            return st;
        if (v[0] != 2 && v[0] != 4 && v[0] != 5 && v[0] != 6)
            return fail_at(p, rec7_line, "record 7: ordinate data type %.0f: expected 2, 4, 5 "
                           "or 6", v[0]);
        if (v[2] != 0 && v[2] != 1)
            return fail_at(p, rec7_line, "record 7: abscissa spacing %.0f: expected 1 (even) "
                           "or 0 (uneven)", v[2]);
        if (v[1] < 1)
            return fail_at(p, rec7_line, "record 7: %.0f values: expected >= 1", v[1]);
        if (v[1] > (double)(SIZE_MAX / 64))
            return fail_at(p, rec7_line, "record 7: %.0f values: too many", v[1]);
        r.ordinate_type = (int)v[0];
        r.n = (size_t)v[1];
        r.even = (int)v[2];
        r.x0 = v[3];
        r.dx = v[4];
        r.z = v[5];
    }

    /* records 8-11 */
    for (int a = 0; a < 4; a++) {
        char what[16];
        snprintf(what, sizeof what, "record %d", 8 + a);
        if ((st = need_line(p, &t, what)))
            return st;
        static const size_t sa[] = {0, 10, 15, 20};
        static const int wa[] = {10, 5, 5, 5};
        long long v[4];
        if ((st = int_fields(p, t, what, sa, wa, 4, v)))
            return st;
        for (int i = 0; i < 4; i++)
            if (v[i] < -99999 || v[i] > INT32_MAX)
                return fail_at(p, p->c.line, "%s field %d = %lld: out of range", what, i + 1,
                               v[i]);
        r.axis[a].data_type = (int)v[0];
        r.axis[a].length_exp = (int)v[1];
        r.axis[a].force_exp = (int)v[2];
        r.axis[a].temp_exp = (int)v[3];
        copy_text(r.axis[a].label, sizeof r.axis[a].label, field(t, 25, 21), 1);
        copy_text(r.axis[a].units, sizeof r.axis[a].units, field(t, 46, SIZE_MAX), 1);
    }

    /* ema ID-line convention */
    int found;
    double v;
    if ((st = id_key(p, r.id, id_line, "exp_window_tau_s", &v, &found)))
        return st;
    if (found)
        r.exp_window_tau_s = v;
    if (r.even) {
        if ((st = id_key(p, r.id, id_line, "df_hz", &v, &found)))
            return st;
        if (found && close_to(v, r.dx, 6e-6))
            r.dx = v;
        if ((st = id_key(p, r.id, id_line, "f0_hz", &v, &found)))
            return st;
        if (found && (close_to(v, r.x0, 6e-6) || fabs(v - r.x0) <= 6e-6 * fabs(r.dx)))
            r.x0 = v;
    }

    /* record 12 */
    int cplx = r.ordinate_type >= 5;
    int dbl = r.ordinate_type == 4 || r.ordinate_type == 6;
    size_t per = (size_t)(cplx ? 2 : 1) + (r.even ? 0 : 1);
    size_t total = r.n * per;
    size_t remaining = p->c.len - p->c.pos;
    size_t width = dbl ? 8 : 4;
    if (r.binary) {
        /* Some writers count the bytes of a complex value once (pyuff: num_pts x 8 for complex
         * doubles) and read by record 7: when the values up to the dataset's end are exactly
         * what record 7 declares, the header's count is the one in error. */
        size_t need = total * width;
        if ((double)need != bh[5]) {
            if (need <= remaining && closes_at(p, p->c.pos + need))
                note_warning(p, head_line, "58b header declares %.0f bytes of values where record "
                             "7 (%zu %s%s values, %zu bytes each) needs %zu; the %zu bytes up to "
                             "the dataset's end match record 7 and were read", bh[5], r.n,
                             cplx ? "complex" : "real", r.even ? "" : " uneven", width, need, need);
            else
                return fail_at(p, head_line, "58b header declares %.0f bytes of values; record 7 "
                               "(%zu %s%s values, %zu bytes each) needs %zu", bh[5], r.n,
                               cplx ? "complex" : "real", r.even ? "" : " uneven", width, need);
        }
        if (need > remaining)
            return fail_at(p, rec7_line + 4, "58b values: %zu bytes declared, only %zu left in "
                           "the file", need, remaining);
    } else if (total > remaining / 2 + 1) {
        return fail_at(p, rec7_line, "record 7 declares %zu values (%zu numbers), more than the "
                       "%zu bytes left in the file can hold", r.n, total, remaining);
    }
    double *vals = ema_calloc(total, sizeof *vals);
    if (!vals)
        return no_memory(p);
    if (r.binary) {
        const unsigned char *b = p->c.buf + p->c.pos;
        for (size_t i = 0; i < total; i++)
            vals[i] = dbl ? get_f64(b + 8 * i, r.big_endian) : get_f32(b + 4 * i, r.big_endian);
        size_t nb = total * width;
        for (const unsigned char *q = b; (q = memchr(q, '\n', (size_t)(b + nb - q))); q++)
            p->c.line++;
        p->c.pos += nb;
        st = expect_end(p, "the 58b values");
    } else {
        static const int p_single[] = {13}, p_even[] = {20}, p_real_uneven[] = {13, 20},
                         p_cplx_uneven[] = {13, 20, 20};
        const int *pat = p_single;
        int np = 1;
        if (dbl && r.even)
            pat = p_even;
        else if (dbl && !cplx)
            pat = p_real_uneven, np = 2;
        else if (dbl)
            pat = p_cplx_uneven, np = 3;
        st = read_values(p, vals, total, pat, np, "record 12");
        if (!st) {
            char after[64];
            snprintf(after, sizeof after, "the %zu declared values", total);
            st = expect_end(p, after);
        }
    }
    if (st) {
        free(vals);
        return st;
    }
    /* split abscissa and ordinate */
    if (r.even) {
        r.y = vals;
    } else {
        r.x = ema_calloc(r.n, sizeof *r.x);
        r.y = ema_calloc(r.n * (cplx ? 2 : 1), sizeof *r.y);
        if (!r.x || !r.y) {
            free(r.x);
            free(r.y);
            free(vals);
            return no_memory(p);
        }
        for (size_t i = 0; i < r.n; i++) {
            r.x[i] = vals[i * per];
            r.y[i * (per - 1)] = vals[i * per + 1];
            if (cplx)
                r.y[2 * i + 1] = vals[i * per + 2];
        }
        free(vals);
    }
    if (grow((void **)&p->f->d58, &p->cap58, p->f->n_58 + 1, sizeof r)) {
        free(r.x);
        free(r.y);
        return no_memory(p);
    }
    p->f->d58[p->f->n_58++] = r;
    return EMA_OK;
}

/* ---- dataset 55 ----------------------------------------------------------------------------- */

static void free_55(ema_uff_55 *m)
{
    free(m->node);
    free(m->values);
}

static ema_status read_55_body(parser *p, ema_uff_55 *m)
{
    static const int p13[] = {13};
    size_t id_line = p->c.line + 1;
    ema_status st = read_id_lines(p, m->id);
    if (st)
        return st;
    text t;
    if ((st = need_line(p, &t, "record 6")))
        return st;
    static const int w6[] = {10, 10, 10, 10, 10, 10};
    double v[8];
    if ((st = numeric_record(p, t, "record 6", w6, "iiiiii", 6, 6, v)))
        return st;
    for (int i = 0; i < 6; i++)
        if (fabs(v[i]) > INT32_MAX)
            return fail_at(p, p->c.line, "record 6 field %d: out of range", i + 1);
    m->model_type = (int)v[0];
    m->analysis_type = (int)v[1];
    m->data_characteristic = (int)v[2];
    m->specific_type = (int)v[3];
    m->data_type = (int)v[4];
    m->n_per_node = (int)v[5];
    if (m->data_type != 2 && m->data_type != 5)
        return fail_at(p, p->c.line, "record 6: data type %d: expected 2 (real) or 5 (complex)",
                       m->data_type);
    if (m->n_per_node < 1 || m->n_per_node > 9)
        return fail_at(p, p->c.line, "record 6: %d values per node: expected 1 to 9",
                       m->n_per_node);

    if ((st = need_line(p, &t, "record 7")))
        return st;
    static const int w7[] = {10, 10, 10, 10, 10, 10, 10, 10};
    if ((st = numeric_record(p, t, "record 7", w7, "iiiiiiii", 8, 2, v)))
        return st;
    if (v[0] < 0 || v[0] > 6)
        return fail_at(p, p->c.line, "record 7: %.0f integer values: expected 0 to 6", v[0]);
    if (v[1] < 0 || v[1] > 12)
        return fail_at(p, p->c.line, "record 7: %.0f real values: expected 0 to 12", v[1]);
    m->n_int = (int)v[0];
    m->n_real = (int)v[1];
    for (int i = 0; i < m->n_int; i++) {
        if (fabs(v[2 + i]) > INT32_MAX)
            return fail_at(p, p->c.line, "record 7 field %d: out of range", 3 + i);
        m->ints[i] = (int)v[2 + i];
    }
    m->mode_number = m->n_int >= 2 ? m->ints[1] : 0;
    if (m->n_real && (st = read_values(p, m->reals, (size_t)m->n_real, p13, 1, "record 8")))
        return st;

    m->frequency_hz = NAN;
    m->damping_ratio = NAN;
    if (m->analysis_type == 2 && m->n_real >= 1) {
        m->frequency_hz = m->reals[0];
        if (m->n_real >= 3)
            m->damping_ratio = m->reals[2];
    } else if ((m->analysis_type == 3 || m->analysis_type == 7) && m->n_real >= 2) {
        double w = hypot(m->reals[0], m->reals[1]);
        m->frequency_hz = w / (2.0 * M_PI);
        m->damping_ratio = w > 0 ? -m->reals[0] / w : NAN;
    } else if (m->analysis_type == 5 && m->n_real >= 1) {
        m->frequency_hz = m->reals[0];
    }
    int found;
    double x;
    if ((st = id_key(p, m->id, id_line, "frequency_hz", &x, &found)))
        return st;
    if (found && (isnan(m->frequency_hz) || close_to(x, m->frequency_hz, 1e-4)))
        m->frequency_hz = x;
    if ((st = id_key(p, m->id, id_line, "damping_ratio", &x, &found)))
        return st;
    if (found && (isnan(m->damping_ratio) || fabs(x - m->damping_ratio) <= 1e-4 * (1 + fabs(x))))
        m->damping_ratio = x;

    /* records 9 and 10, per node, until the closing -1 */
    size_t per = (size_t)m->n_per_node * (m->data_type == 5 ? 2 : 1);
    size_t cap_nodes = 0, cap_vals = 0;
    for (;;) {
        if (!next_line(&p->c, &t))
            return fail_at(p, p->c.line, "file ends without the '    -1' closing the dataset");
        if (is_delim(t))
            break;
        if (is_blank(t))
            continue;
        long long node;
        text f = field(t, 0, 10);
        if (parse_int(f, &node) != NUM_OK || !is_blank(field(t, 10, SIZE_MAX))) {
            if (parse_int(t, &node) != NUM_OK) {
                char ex[40];
                show(ex, sizeof ex, t);
                return fail_at(p, p->c.line, "record 9 '%s': expected a node number", ex);
            }
        }
        if (node < INT32_MIN || node > INT32_MAX)
            return fail_at(p, p->c.line, "record 9: node %lld out of range", node);
        if (grow((void **)&m->node, &cap_nodes, m->n_nodes + 1, sizeof(int)) ||
            grow((void **)&m->values, &cap_vals, (m->n_nodes + 1) * per, sizeof(double)))
            return no_memory(p);
        m->node[m->n_nodes] = (int)node;
        if ((st = read_values(p, m->values + m->n_nodes * per, per, p13, 1, "record 10")))
            return st;
        m->n_nodes++;
    }
    return EMA_OK;
}

static ema_status read_55(parser *p)
{
    ema_uff_55 m;
    memset(&m, 0, sizeof m);
    ema_status st = read_55_body(p, &m);
    if (!st && grow((void **)&p->f->d55, &p->cap55, p->f->n_55 + 1, sizeof m))
        st = no_memory(p);
    if (st) {
        free_55(&m);
        return st;
    }
    p->f->d55[p->f->n_55++] = m;
    return EMA_OK;
}

/* ---- datasets 15 and 2411 ------------------------------------------------------------------- */

static ema_status add_node(parser *p, const double *v, int dataset)
{
    for (int i = 0; i < 4; i++)
        if (fabs(v[i]) > INT32_MAX)
            return fail_at(p, p->c.line, "node field %d: out of range", i + 1);
    if (grow((void **)&p->f->nodes, &p->capnodes, p->f->n_nodes + 1, sizeof(ema_uff_node)))
        return no_memory(p);
    ema_uff_node *nd = &p->f->nodes[p->f->n_nodes++];
    nd->label = (int)v[0];
    nd->def_cs = (int)v[1];
    nd->disp_cs = (int)v[2];
    nd->color = (int)v[3];
    nd->xyz[0] = v[4];
    nd->xyz[1] = v[5];
    nd->xyz[2] = v[6];
    nd->dataset = dataset;
    return EMA_OK;
}

static ema_status read_nodes(parser *p, int dataset)
{
    text t;
    ema_status st;
    for (;;) {
        if (!next_line(&p->c, &t))
            return fail_at(p, p->c.line, "file ends without the '    -1' closing the dataset");
        if (is_delim(t))
            return EMA_OK;
        if (is_blank(t))
            continue;
        double v[7];
        if (dataset == 15) {
            static const int w[] = {10, 10, 10, 10, 13, 13, 13};
            if ((st = numeric_record(p, t, "record 1", w, "iiiirrr", 7, 7, v)))
                return st;
        } else {
            static const int w1[] = {10, 10, 10, 10}, w2[] = {25, 25, 25};
            if ((st = numeric_record(p, t, "record 1", w1, "iiii", 4, 4, v)))
                return st;
            if ((st = need_line(p, &t, "record 2 (coordinates)")))
                return st;
            if ((st = numeric_record(p, t, "record 2", w2, "rrr", 3, 3, v + 4)))
                return st;
        }
        if ((st = add_node(p, v, dataset)))
            return st;
    }
}

/* ---- other datasets ------------------------------------------------------------------------- */

static const char *dataset_name(int ds)
{
    switch (ds) {
    case 151: return "header";
    case 164: return "units";
    case 18: case 2420: return "coordinate systems";
    case 82: return "trace lines";
    case 1858: return "dataset 58 qualifiers";
    case 2412: return "elements";
    case 2414: return "analysis results";
    case 2467: return "groups";
    default: return "not supported";
    }
}

static ema_status skip_dataset(parser *p, int ds, text head, const char *after_num)
{
    size_t line = p->c.line;
    if (*after_num == 'b' || *after_num == 'B') {
        /* a binary dataset: ASCII line count and byte count as in the 58b header */
        static const int w[] = {6, 6, 12, 12, 6, 6, 12, 12};
        double bh[8];
        text rest = {after_num + 1, head.n - (size_t)(after_num + 1 - head.s)};
        ema_status st = numeric_record(p, rest, "binary header", w, "iiiiiiii", 8, 4, bh);
        if (st)
            return st;
        text t;
        for (double i = 0; i < bh[2]; i++)
            if ((st = need_line(p, &t, "the binary dataset's ASCII lines")))
                return st;
        if (bh[3] < 0 || bh[3] > (double)(p->c.len - p->c.pos))
            return fail_at(p, line, "binary dataset declares %.0f bytes, %zu left in the file",
                           bh[3], p->c.len - p->c.pos);
        size_t nb = (size_t)bh[3];
        const unsigned char *b = p->c.buf + p->c.pos;
        for (const unsigned char *q = b; (q = memchr(q, '\n', (size_t)(b + nb - q))); q++)
            p->c.line++;
        p->c.pos += nb;
        if ((st = expect_end(p, "the binary values")))
            return st;
    } else {
        text t;
        for (;;) {
            if (!next_line(&p->c, &t))
                return fail_at(p, p->c.line, "file ends without the '    -1' closing the dataset");
            if (is_delim(t))
                break;
        }
    }
    if (grow((void **)&p->f->skipped, &p->capskip, p->f->n_skipped + 1, sizeof(ema_uff_note)))
        return no_memory(p);
    ema_uff_note *n = &p->f->skipped[p->f->n_skipped++];
    n->dataset = ds;
    n->line = line;
    snprintf(n->text, sizeof n->text, "dataset %d at line %zu: not read (%s)", ds, line,
             dataset_name(ds));
    return EMA_OK;
}

/* ---- file ----------------------------------------------------------------------------------- */

void ema_uff_file_free(ema_uff_file *f)
{
    if (!f)
        return;
    for (size_t i = 0; i < f->n_58; i++) {
        free(f->d58[i].x);
        free(f->d58[i].y);
    }
    free(f->d58);
    for (size_t i = 0; i < f->n_55; i++)
        free_55(&f->d55[i]);
    free(f->d55);
    free(f->nodes);
    free(f->skipped);
    free(f);
}

static ema_status parse_all(parser *p)
{
    text t;
    while (next_line(&p->c, &t)) {
        if (is_blank(t))
            continue;
        if (!is_delim(t)) {
            char ex[40];
            show(ex, sizeof ex, t);
            return fail_at(p, p->c.line, "'%s': expected '    -1' opening a dataset", ex);
        }
        /* repeated "-1" lines (empty datasets): the last one opens the dataset */
        int more;
        while ((more = next_line(&p->c, &t)) && is_delim(t))
            ;
        if (!more)
            break; /* a stray closing -1 at the end of the file */
        text num = trim(t);
        size_t k = 0;
        long long ds = 0;
        while (k < num.n && k < 9 && is_digit(num.s[k]))
            ds = ds * 10 + (num.s[k++] - '0');
        if (k == 0 || (k < num.n && !is_blank_char(num.s[k]) && num.s[k] != 'b' &&
                       num.s[k] != 'B')) {
            char ex[40];
            show(ex, sizeof ex, t);
            return fail_at(p, p->c.line, "'%s': expected a dataset number", ex);
        }
        const char *after = num.s + k;
        static const char nul = '\0';
        if (k == num.n)
            after = &nul;
        p->ds = (int)ds;
        ema_status st;
        switch (ds) {
        case 58:
            p->ds_index = ++p->n58;
            st = read_58(p, t, after);
            break;
        case 55:
            p->ds_index = ++p->n55;
            st = *after == 'b' || *after == 'B' ? skip_dataset(p, 55, t, after) : read_55(p);
            break;
        case 15:
        case 2411:
            p->ds_index = ds == 15 ? ++p->n15 : ++p->n2411;
            st = *after == 'b' || *after == 'B' ? skip_dataset(p, (int)ds, t, after)
                                                 : read_nodes(p, (int)ds);
            break;
        default:
            p->ds_index = 1;
            st = skip_dataset(p, (int)ds, t, after);
            break;
        }
        p->ds = 0;
        if (st)
            return st;
    }
    return EMA_OK;
}

ema_status ema_uff_parse(const char *name, const void *data, size_t size, ema_uff_file **out,
                         ema_error *err)
{
    *out = NULL;
    parser p;
    memset(&p, 0, sizeof p);
    p.name = name ? name : "(memory)";
    p.err = err;
    p.c.buf = data;
    p.c.len = data ? size : 0;
    p.f = ema_calloc(1, sizeof *p.f);
    if (!p.f)
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", p.name);
    ema_status st = parse_all(&p);
    if (st) {
        ema_uff_file_free(p.f);
        return st;
    }
    *out = p.f;
    return EMA_OK;
}

/* Whole content of a stream. */
static ema_status slurp(FILE *fp, const char *path, unsigned char **buf, size_t *len,
                        ema_error *err)
{
    size_t cap = 1 << 16, n = 0;
    unsigned char *b = malloc(cap);
    if (!b)
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    for (;;) {
        if (n == cap) {
            if (cap > SIZE_MAX / 2) {
                free(b);
                return ema_fail(err, EMA_ENOMEM, "%s: file too large", path);
            }
            unsigned char *q = realloc(b, cap * 2);
            if (!q) {
                free(b);
                return ema_fail(err, EMA_ENOMEM, "%s: file too large for memory", path);
            }
            b = q;
            cap *= 2;
        }
        size_t got = fread(b + n, 1, cap - n, fp);
        n += got;
        if (got == 0)
            break;
    }
    if (ferror(fp)) {
        int e = errno;
        free(b);
        return ema_fail(err, EMA_EIO, "%s: read error: %s", path, strerror(e));
    }
    *buf = b;
    *len = n;
    return EMA_OK;
}

ema_status ema_uff_read(const char *path, ema_uff_file **out, ema_error *err)
{
    *out = NULL;
    if (!path || !path[0])
        return ema_fail(err, EMA_EINVAL, "empty input path");
    int is_stdin = strcmp(path, "-") == 0;
    FILE *fp = is_stdin ? stdin : fopen(path, "rb");
    if (!fp)
        return ema_fail(err, EMA_EIO, "%s: cannot open: %s", path, strerror(errno));
    unsigned char *buf = NULL;
    size_t len = 0;
    ema_status st = slurp(fp, path, &buf, &len, err);
    if (!is_stdin)
        fclose(fp);
    if (st)
        return st;
    st = ema_uff_parse(path, buf, len, out, err);
    free(buf);
    return st;
}
