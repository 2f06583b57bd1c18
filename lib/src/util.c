/* Atomic output files, the FFTW planner lock and direction names. */
#include <errno.h>
#include <float.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "ema/io.h"
#include "ema/points.h"
#include "fftw_private.h"
#include "internal.h"

/* FFTW's planner keeps global state of its own; this lock only serialises access to it. */
static pthread_mutex_t fftw_planner_mutex = PTHREAD_MUTEX_INITIALIZER;

void ema_fftw_lock(void)
{
    pthread_mutex_lock(&fftw_planner_mutex);
}

void ema_fftw_unlock(void)
{
    pthread_mutex_unlock(&fftw_planner_mutex);
}

void ema_outfile_tmp_name(char *buf, size_t cap, const char *path, long pid)
{
    snprintf(buf, cap, "%s.tmp.%ld", path, pid);
}

ema_status ema_outfile_open(ema_outfile *of, const char *path, ema_error *err)
{
    memset(of, 0, sizeof *of);
    if (!path || !path[0])
        return ema_fail(err, EMA_EINVAL, "empty output path");
    if (strlen(path) >= sizeof of->path)
        return ema_fail(err, EMA_EINVAL, "%.64s...: output path too long", path);
    ema_strlcpy(of->path, path, sizeof of->path);
    if (strcmp(path, "-") == 0) {
        of->is_stdout = 1;
        of->fp = stdout;
        return EMA_OK;
    }
    /* A device or FIFO (/dev/null, a pipe) is written in place: renaming a temporary file over
     * it would replace the device node by a regular file. */
    struct stat sb;
    if (stat(path, &sb) == 0 && !S_ISREG(sb.st_mode)) {
        if (S_ISDIR(sb.st_mode))
            return ema_fail(err, EMA_EIO, "%s: is a folder, expected a file", path);
        of->fp = fopen(path, "wb");
        if (!of->fp)
            return ema_fail(err, EMA_EIO, "%s: cannot open for writing: %s", path, strerror(errno));
        return EMA_OK;
    }
    ema_outfile_tmp_name(of->tmp_path, sizeof of->tmp_path, path, (long)getpid());
    of->fp = fopen(of->tmp_path, "wb");
    if (!of->fp) {
        int e = errno;
        of->tmp_path[0] = '\0';
        return ema_fail(err, EMA_EIO, "%s: cannot create: %s", path, strerror(e));
    }
    return EMA_OK;
}

ema_status ema_outfile_commit(ema_outfile *of, ema_error *err)
{
    if (!of->fp)
        return ema_fail(err, EMA_EINVAL, "%s: output not open", of->path);
    if (of->is_stdout) {
        int bad = fflush(stdout) != 0 || ferror(stdout);
        of->fp = NULL;
        return bad ? ema_fail(err, EMA_EIO, "-: write error on stdout") : EMA_OK;
    }
    int bad = ferror(of->fp) || fflush(of->fp) != 0;
    int e = errno;
    if (!bad && fsync(fileno(of->fp)) != 0 && errno != EINVAL)
        bad = 1, e = errno;
    if (fclose(of->fp) != 0 && !bad)
        bad = 1, e = errno;
    of->fp = NULL;
    if (!of->tmp_path[0]) /* written in place (a device or FIFO) */
        return bad ? ema_fail(err, EMA_EIO, "%s: write failed: %s", of->path, strerror(e)) : EMA_OK;
    if (!bad && rename(of->tmp_path, of->path) != 0)
        bad = 1, e = errno;
    if (bad) {
        unlink(of->tmp_path);
        of->tmp_path[0] = '\0';
        return ema_fail(err, EMA_EIO, "%s: write failed: %s", of->path, strerror(e));
    }
    of->tmp_path[0] = '\0';
    return EMA_OK;
}

void ema_outfile_abort(ema_outfile *of)
{
    if (of->fp && !of->is_stdout)
        fclose(of->fp);
    of->fp = NULL;
    if (of->tmp_path[0])
        unlink(of->tmp_path);
    of->tmp_path[0] = '\0';
}

static const struct {
    const char *name;
    int code;
} dir_names[] = {
    {"scalar", 0}, {"radial", 1}, {"tangential", 2}, {"axial", 3},
    {"+radial", 1}, {"+tangential", 2}, {"+axial", 3},
    {"-radial", -1}, {"-tangential", -2}, {"-axial", -3},
    {"x", 1}, {"y", 2}, {"z", 3}, {"+x", 1}, {"+y", 2}, {"+z", 3}, {"-x", -1}, {"-y", -2},
    {"-z", -3},
};

int ema_direction_parse(const char *name, int *code)
{
    if (!name)
        return -1;
    for (size_t i = 0; i < sizeof dir_names / sizeof dir_names[0]; i++)
        if (strcasecmp(name, dir_names[i].name) == 0) {
            *code = dir_names[i].code;
            return 0;
        }
    return -1;
}

const char *ema_direction_name(int code)
{
    switch (code) {
    case 0: return "scalar";
    case 1: return "radial";
    case 2: return "tangential";
    case 3: return "axial";
    case -1: return "-radial";
    case -2: return "-tangential";
    case -3: return "-axial";
    case 4: return "rx";
    case 5: return "ry";
    case 6: return "rz";
    case -4: return "-rx";
    case -5: return "-ry";
    case -6: return "-rz";
    default: return "unknown";
    }
}

static const char digit_pairs[201] = "0001020304050607080910111213141516171819202122232425262728"
                                     "2930313233343536373839404142434445464748495051525354555657"
                                     "5859606162636465666768697071727374757677787980818283848586"
                                     "87888990919293949596979899";

#if defined(__GNUC__)
#define EMA_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define EMA_ALWAYS_INLINE inline
#endif

/* Digits from a fixed-point fraction: y = n ceil(2^52 / 10^j) holds n / 10^j with 52 fraction
 * bits, a little above it; the integer part is the leading digit or pair, and the fraction times
 * 100 (or 10) the next. The constants are checked for every n of their range (n < 10^8 with
 * 10^6, n < 10^6 with 10^5, n < 10^5 with 10^4), so no quotient is off by one. */
#define FRAC_BITS 52
#define FRAC_MASK ((UINT64_C(1) << FRAC_BITS) - 1)

static EMA_ALWAYS_INLINE uint64_t put_pair(char *dst, uint64_t y)
{
    memcpy(dst, digit_pairs + 2 * (y >> FRAC_BITS), 2);
    return (y & FRAC_MASK) * 100;
}

/* Exactly 8 digits of x < 10^8. */
static EMA_ALWAYS_INLINE void put_8(char *dst, uint32_t x)
{
    uint64_t y = (uint64_t)x * UINT64_C(4503599628);
    y = put_pair(dst, y);
    y = put_pair(dst + 2, y);
    y = put_pair(dst + 4, y);
    put_pair(dst + 6, y);
}

/* Exactly ndig decimal digits of x < 10^ndig (1 <= ndig <= 16), zero-padded. */
static void put_digits(char *dst, uint64_t x, int ndig)
{
    while (ndig > 8) {
        uint64_t q = x / 100000000u;
        put_8(dst + ndig - 8, (uint32_t)(x - 100000000u * q));
        x = q;
        ndig -= 8;
    }
    unsigned v = (unsigned)x;
    for (; ndig >= 2; ndig -= 2) {
        unsigned q = v / 100;
        memcpy(dst + ndig - 2, digit_pairs + 2 * (v - 100 * q), 2);
        v = q;
    }
    if (ndig)
        dst[0] = (char)('0' + v);
}

static const double p10[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                               1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                               1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
static const uint64_t i10[17] = {1ULL,
                                 10ULL,
                                 100ULL,
                                 1000ULL,
                                 10000ULL,
                                 100000ULL,
                                 1000000ULL,
                                 10000000ULL,
                                 100000000ULL,
                                 1000000000ULL,
                                 10000000000ULL,
                                 100000000000ULL,
                                 1000000000000ULL,
                                 10000000000000ULL,
                                 100000000000000ULL,
                                 1000000000000000ULL,
                                 10000000000000000ULL};

/* 5^k, k <= 22 (< 2^52) */
static const uint64_t pow5[23] = {
    1ULL,           5ULL,            25ULL,            125ULL,           625ULL,
    3125ULL,        15625ULL,        78125ULL,         390625ULL,        1953125ULL,
    9765625ULL,     48828125ULL,     244140625ULL,     1220703125ULL,    6103515625ULL,
    30517578125ULL, 152587890625ULL, 762939453125ULL,  3814697265625ULL, 19073486328125ULL,
    95367431640625ULL, 476837158203125ULL, 2384185791015625ULL};

/* The 128-bit product a b as hi:lo, from 32-bit halves. */
static void mul_64(uint64_t a, uint64_t b, uint64_t *hi, uint64_t *lo)
{
    uint64_t a0 = a & 0xffffffffu, a1 = a >> 32, b0 = b & 0xffffffffu, b1 = b >> 32;
    uint64_t p00 = a0 * b0, p01 = a0 * b1, p10_ = a1 * b0, p11 = a1 * b1;
    uint64_t mid = (p00 >> 32) + (p01 & 0xffffffffu) + (p10_ & 0xffffffffu);
    *lo = (mid << 32) | (p00 & 0xffffffffu);
    *hi = p11 + (p01 >> 32) + (p10_ >> 32) + (mid >> 32);
}

/* hi:lo shifted left by s < 128 bits (the caller knows nothing is lost). */
static void shl_128(uint64_t *hi, uint64_t *lo, int s)
{
    if (s >= 64) {
        *hi = *lo << (s - 64);
        *lo = 0;
    } else if (s > 0) {
        *hi = *hi << s | *lo >> (64 - s);
        *lo <<= s;
    }
}

/* Where a 10^k lies against t + 1/2, exactly: 1 above, -1 below, 0 at it (a normal, 0 <= k <= 22,
 * t = floor(a 10^k) < 2^53). a = m 2^q with an integer m < 2^53, 10^k = 5^k 2^k, so the
 * question is whether m 5^k 2^(q + k + 1) is above 2 t + 1: integers of at most 107 bits (their
 * ratio is near 1) once the power of two is moved to the side where it is positive. */
static int cmp_half(double a, int k, uint64_t t)
{
    uint64_t u;
    memcpy(&u, &a, sizeof u);
    uint64_t m = (u & ((UINT64_C(1) << 52) - 1)) | UINT64_C(1) << 52;
    int sh = (int)(u >> 52) - 1075 + k + 1;
    uint64_t ph, pl, rh = 0, rl = 2 * t + 1;
    mul_64(m, pow5[k], &ph, &pl);
    if (sh >= 0)
        shl_128(&ph, &pl, sh);
    else
        shl_128(&rh, &rl, -sh);
    if (ph != rh)
        return ph > rh ? 1 : -1;
    return pl > rl ? 1 : pl < rl ? -1 : 0;
}

/* The prec + 1 significant digits of a > 0 (normal, within 1e+-280) rounded to nearest, and its
 * decimal exponent: a = digits 10^(e - prec) within half a unit of the last digit. ok = 0 when
 * the digits are left to printf (a exactly halfway, or too near halfway to decide outside the
 * exact range of cmp_half).
 *
 * The scaling s = a 10^k is one correctly rounded multiplication or division by an exact power
 * of ten for |k| <= 22 (|s - a 10^k| <= 2^-53 s), or ceil(|k| / 22) of them; s < 2^53, so its
 * integer part t and fraction f = s - t are exact, and unless |f - 1/2| is within the bound of
 * the error (taken twice over), t + (f > 1/2) is the correctly rounded a 10^k; within it, the
 * exact comparison decides. The exponent starts from the binary one: a in [2^(b - 1), 2^b) has
 * floor(log10 a) = floor((b - 1) log10 2) or one more (1233 / 4096 for log10 2, offset so that
 * the shift floors a non-negative number); digits that come out one too many or too few move
 * it. */
typedef struct {
    uint64_t digits;
    int e;
    int ok;
} e_digits_t;

static e_digits_t e_digits_any(double a, int prec, int e)
{
    e_digits_t r = {0, 0, 0};
    for (int tries = 0; tries < 4; tries++) {
        int k = prec - e, kk = k, ops = 1;
        double s = a;
        if (k >= 0) {
            for (; k > 22; k -= 22, ops++)
                s *= 1e22;
            s *= p10[k];
        } else {
            int q = -k;
            for (; q > 22; q -= 22, ops++)
                s /= 1e22;
            s /= p10[q];
        }
        if (!(s < 9007199254740992.0))
            return r;
        uint64_t t = (uint64_t)s;
        double f = s - (double)t;
        if (fabs(f - 0.5) <= s * (double)ops * 0x1p-52 + 0x1p-50) {
            if (kk < 0 || kk > 22)
                return r;
            int c = cmp_half(a, kk, t);
            if (c == 0)
                return r;
            t += c > 0;
        } else {
            t += f > 0.5;
        }
        if (t >= i10[prec + 1]) {
            e++;
        } else if (t < i10[prec]) {
            e--;
        } else {
            r.digits = t;
            r.e = e;
            r.ok = 1;
            return r;
        }
    }
    return r;
}

/* e_digits_any with its usual case inline: one multiplication by 10^k, 0 <= k <= 22 (numbers
 * from 10^(prec - 22) to 10^(prec + 1)). With a single correctly rounded operation no bound is
 * needed: t + 1/2 is a double (s < 2^52) and rounding is monotonic, so s lies on the same side of
 * t + 1/2 as a 10^k does, or on it; only s = t + 1/2 is left to the exact comparison. */
static EMA_ALWAYS_INLINE e_digits_t e_digits(double a, int prec)
{
    uint64_t u;
    memcpy(&u, &a, sizeof u);
    int b = (int)(u >> 52) - 1022;
    int e = (((b - 1 + 4096) * 1233) >> 12) - 1233;
    for (int tries = 0; tries < 2; tries++) {
        unsigned k = (unsigned)(prec - e);
        if (k > 22)
            break;
        double s = a * p10[k];
        if (!(s < 4503599627370496.0))
            break;
        int64_t t = (int64_t)s;
        double f = s - (double)t;
        if (f == 0.5)
            break;
        t += f > 0.5;
        if (t >= (int64_t)i10[prec + 1]) {
            e++;
        } else if (t < (int64_t)i10[prec]) {
            e--;
        } else {
            e_digits_t r = {(uint64_t)t, e, 1};
            return r;
        }
    }
    return e_digits_any(a, prec, e);
}

/* The longest text of one number: sign, prec + 1 digits, point, E, sign, three digits. */
static int e_room(int width, int prec)
{
    return width > prec + 8 ? width : prec + 8;
}

/* v as printf's "%W.PE" into buf (room for e_room(width, prec) characters), on the fast path;
 * returns the characters written, or 0 when printf must (non-finite values, subnormals and
 * their neighbourhood, precisions beyond 14 digits, exact halfway cases, a compiler that
 * evaluates doubles in a wider format). */
static EMA_ALWAYS_INLINE int format_e_fast(char *buf, double v, int width, int prec)
{
#if defined(FLT_EVAL_METHOD) && FLT_EVAL_METHOD != 0
    /* the error bound of e_digits does not hold */
    (void)buf, (void)v, (void)width, (void)prec;
    return 0;
#else
    double a = fabs(v);
    e_digits_t r = {0, 0, 1};
    if (prec < 0 || prec > 14)
        return 0;
    if (a != 0) {
        if (!(a >= 1e-280 && a <= 1e280))
            return 0;
        r = e_digits(a, prec);
        if (!r.ok)
            return 0;
    }
    uint64_t d = r.digits;
    int e = r.e, neg = signbit(v) != 0, ae = e < 0 ? -e : e;
    int n = neg + (prec > 0 ? prec + 2 : 1) + (ae >= 100 ? 5 : 4);
    int pad = width > n ? width - n : 0;
    char *o = buf;
    /* eight blanks at once (room is at least 8; what is not padding is overwritten) */
    memcpy(o, "        ", 8);
    for (int i = 8; i < pad; i++)
        o[i] = ' ';
    o += pad;
    *o = '-';
    o += neg;
    if (prec == 12) {
        /* the UFF double layout (E20.12): 13 digits = 1 + 2 + 2 + 8 */
        uint64_t hi = d / 100000000u;
        uint64_t y = hi * UINT64_C(450359962738);
        o[0] = (char)('0' + (y >> FRAC_BITS));
        o[1] = '.';
        y = (y & FRAC_MASK) * 100;
        y = put_pair(o + 2, y);
        put_pair(o + 4, y);
        put_8(o + 6, (uint32_t)(d - 100000000u * hi));
        o += 14;
    } else if (prec == 5) {
        /* the UFF single layout (E13.5): 6 digits = 1 + 2 + 2 + 1 */
        uint64_t y = d * UINT64_C(45035996274);
        o[0] = (char)('0' + (y >> FRAC_BITS));
        o[1] = '.';
        y = (y & FRAC_MASK) * 100;
        y = put_pair(o + 2, y);
        memcpy(o + 4, digit_pairs + 2 * (y >> FRAC_BITS), 2);
        o[6] = (char)('0' + (((y & FRAC_MASK) * 10) >> FRAC_BITS));
        o += 7;
    } else {
        /* the digits one place to the right, then the first moved in front of the point */
        put_digits(o + 1, d, prec + 1);
        o[0] = o[1];
        if (prec > 0) {
            o[1] = '.';
            o += prec + 2;
        } else {
            o += 1;
        }
    }
    o[0] = 'E';
    o[1] = e < 0 ? '-' : '+';
    if (ae >= 100) {
        o[2] = (char)('0' + ae / 100);
        ae %= 100;
        o++;
    }
    memcpy(o + 2, digit_pairs + 2 * ae, 2);
    return pad + n;
#endif
}

/* "E-11" .. "E+14": the exponents of put_e20_12 */
static const char e20_exponents[26][4] = {
    {'E', '-', '1', '1'}, {'E', '-', '1', '0'}, {'E', '-', '0', '9'}, {'E', '-', '0', '8'},
    {'E', '-', '0', '7'}, {'E', '-', '0', '6'}, {'E', '-', '0', '5'}, {'E', '-', '0', '4'},
    {'E', '-', '0', '3'}, {'E', '-', '0', '2'}, {'E', '-', '0', '1'}, {'E', '+', '0', '0'},
    {'E', '+', '0', '1'}, {'E', '+', '0', '2'}, {'E', '+', '0', '3'}, {'E', '+', '0', '4'},
    {'E', '+', '0', '5'}, {'E', '+', '0', '6'}, {'E', '+', '0', '7'}, {'E', '+', '0', '8'},
    {'E', '+', '0', '9'}, {'E', '+', '1', '0'}, {'E', '+', '1', '1'}, {'E', '+', '1', '2'},
    {'E', '+', '1', '3'}, {'E', '+', '1', '4'}};

/* The UFF double layout "%20.12E" of v into o (20 characters, no terminator) where its
 * exponent is -10 .. 14 (two exponent digits, one or two blanks in front), on the argument of
 * e_digits with one change: when the first scaling gives 14 digits (the exponent estimate one
 * too low), the second uses the next power down at once; and a 13-digit result that rounds up to
 * 10^13 is 10^12 with the next exponent (the exact value is then within half a unit of 10^13,
 * nowhere near a tie one digit up). Returns 20, or 0 when the caller must take the general path
 * (other exponents, zeros, subnormals, ties and near-estimates to decide exactly). */
static EMA_ALWAYS_INLINE int put_e20_12(char *o, double v)
{
#if defined(FLT_EVAL_METHOD) && FLT_EVAL_METHOD != 0
    (void)o, (void)v;
    return 0;
#else
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    int be = (int)(u >> 52) & 0x7ff;
    int e = (((be - 1023 + 4096) * 1233) >> 12) - 1233;
    /* zeros, subnormals (e < -300), infinities and NaN (e > 300) fall outside too */
    unsigned k = (unsigned)(12 - e);
    if (k > 22)
        return 0;
    double a = fabs(v), s = a * p10[k];
    if (s >= 1e13) {
        if (k == 0)
            return 0;
        e++;
        s = a * p10[k - 1];
    }
    int64_t t = (int64_t)s;
    double f = s - (double)t;
    if (f == 0.5 || t < INT64_C(1000000000000))
        return 0;
    t += f > 0.5;
    if (t == INT64_C(10000000000000))
        t = INT64_C(1000000000000), e++;
    uint64_t d = (uint64_t)t;
    memcpy(o, u >> 63 ? " -" : "  ", 2);
    /* 13 digits = 1 + 2 + 2 + 8, as in format_e_fast */
    uint64_t hi = d / 100000000u;
    uint64_t y = hi * UINT64_C(450359962738);
    o[2] = (char)('0' + (y >> FRAC_BITS));
    o[3] = '.';
    y = (y & FRAC_MASK) * 100;
    y = put_pair(o + 4, y);
    put_pair(o + 6, y);
    put_8(o + 8, (uint32_t)(d - 100000000u * hi));
    memcpy(o + 16, e20_exponents[e + 11], 4);
    return 20;
#endif
}

int ema_format_e(char *buf, size_t cap, double v, int width, int prec)
{
    if (width == 20 && prec == 12 && cap > 20 && put_e20_12(buf, v)) {
        buf[20] = '\0';
        return 20;
    }
    if (cap > (size_t)e_room(width, prec)) {
        int n = format_e_fast(buf, v, width, prec);
        if (n > 0) {
            buf[n] = '\0';
            return n;
        }
    }
    return snprintf(buf, cap, "%*.*E", width, prec, v);
}

/* One number of ema_format_e20_lines. */
static EMA_ALWAYS_INLINE size_t put_e20_any(char *o, double v)
{
    int m = put_e20_12(o, v);
    if (m == 0)
        m = format_e_fast(o, v, 20, 12);
    if (m <= 0)
        m = snprintf(o, 21, "%20.12E", v);
    return (size_t)m;
}

size_t ema_format_e20_lines(char *buf, const double *v, size_t n, size_t per_line)
{
    size_t k = 0, i = 0;
    if (per_line == 4)
        for (; i + 4 <= n; i += 4) {
            k += put_e20_any(buf + k, v[i]);
            k += put_e20_any(buf + k, v[i + 1]);
            k += put_e20_any(buf + k, v[i + 2]);
            k += put_e20_any(buf + k, v[i + 3]);
            buf[k++] = '\n';
        }
    for (size_t col = 0; i < n; i++) {
        k += put_e20_any(buf + k, v[i]);
        if (++col == per_line || i + 1 == n) {
            buf[k++] = '\n';
            col = 0;
        }
    }
    return k;
}

/* Several numbers in a row: the same text as ema_format_e for each, with one case per layout so
 * that the compiler specialises the fast path. */
static EMA_ALWAYS_INLINE size_t format_e_row(char *buf, const double *v, size_t n, int width,
                                             int prec)
{
    size_t room = (size_t)e_room(width, prec) + 1, k = 0;
    for (size_t i = 0; i < n; i++) {
        int m = format_e_fast(buf + k, v[i], width, prec);
        if (m <= 0)
            m = snprintf(buf + k, room, "%*.*E", width, prec, v[i]);
        k += (size_t)m;
    }
    return k;
}

size_t ema_format_e_row(char *buf, const double *v, size_t n, int width, int prec)
{
    if (width == 20 && prec == 12)
        return format_e_row(buf, v, n, 20, 12);
    if (width == 13 && prec == 5)
        return format_e_row(buf, v, n, 13, 5);
    return format_e_row(buf, v, n, width, prec);
}
