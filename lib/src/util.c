/* Atomic output files, the FFTW planner lock and direction names. */
#include <errno.h>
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

/* Exactly 8 digits of x < 10^8: four pairs, divisions by constants (multiplications). */
static void put_8(char *dst, unsigned x)
{
    unsigned hi = x / 10000, lo = x % 10000;
    memcpy(dst, digit_pairs + 2 * (hi / 100), 2);
    memcpy(dst + 2, digit_pairs + 2 * (hi % 100), 2);
    memcpy(dst + 4, digit_pairs + 2 * (lo / 100), 2);
    memcpy(dst + 6, digit_pairs + 2 * (lo % 100), 2);
}

/* Write the decimal digits of x (< 10^ndig, ndig <= 16) as exactly ndig characters,
 * zero-padded. */
static void put_digits(char *dst, unsigned long long x, int ndig)
{
    if (ndig > 8) {
        put_8(dst + ndig - 8, (unsigned)(x % 100000000ULL));
        x /= 100000000ULL;
        ndig -= 8;
    }
    unsigned v = (unsigned)x;
    if (ndig == 8) {
        put_8(dst, v);
        return;
    }
    for (int i = ndig; i >= 2;) {
        unsigned d = v % 100;
        v /= 100;
        i -= 2;
        memcpy(dst + i, digit_pairs + 2 * d, 2);
        if (i == 1)
            dst[0] = (char)('0' + v);
    }
    if (ndig == 1)
        dst[0] = (char)('0' + v);
}

int ema_format_e(char *buf, size_t cap, double v, int width, int prec)
{
    static const double p10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,
                                 1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17,
                                 1e18, 1e19, 1e20, 1e21, 1e22};
    static const unsigned long long i10[] = {1ULL,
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
    double a = fabs(v);
    if (!isfinite(v) || prec < 0 || prec > 14 || (a != 0 && (a < 1e-280 || a > 1e280)))
        return snprintf(buf, cap, "%*.*E", width, prec, v);
    unsigned long long digits = 0;
    int e = 0;
    if (a != 0) {
        /* decimal exponent from the binary one (within one), then corrected: a = m 2^b2 with m
         * in [0.5, 1) (a is normal here); floor((b2 - 1) log10 2) in integers, 1233 / 4096 for
         * log10 2, offset so that the shift floors a non-negative number */
        uint64_t u;
        memcpy(&u, &a, sizeof u);
        int b2 = (int)((u >> 52) & 0x7ff) - 1022;
        e = (((b2 - 1 + 4096) * 1233) >> 12) - 1233;
        for (int tries = 0; tries < 4; tries++) {
            int k = prec - e; /* digits = round(a * 10^k) */
            double s = a;
            if (k >= 0) {
                while (k > 22)
                    s *= 1e22, k -= 22;
                s *= p10[k];
            } else {
                int q = -k;
                while (q > 22)
                    s /= 1e22, q -= 22;
                s /= p10[q];
            }
            digits = (unsigned long long)(s + 0.5); /* s < 10^15: s + 0.5 is exact enough */
            if (digits >= i10[prec + 1])
                e++;
            else if (digits < i10[prec])
                e--;
            else
                break;
        }
    }
    /* sign, d.ddd, E, sign, two or three exponent digits */
    int neg = v < 0 || (v == 0 && signbit(v)), ae = e < 0 ? -e : e;
    int n = neg + 1 + (prec > 0 ? prec + 1 : 0) + 2 + (ae >= 100 ? 3 : 2);
    int pad = width > n ? width - n : 0;
    if ((size_t)(pad + n) + 1 > cap)
        return snprintf(buf, cap, "%*.*E", width, prec, v);
    char *o = buf;
    int sp = pad;
    for (; sp >= 2; sp -= 2, o += 2)
        memcpy(o, "  ", 2);
    if (sp)
        *o++ = ' ';
    if (neg)
        *o++ = '-';
    if (prec == 12) {
        /* the UFF double layout (E20.12): 13 digits = 5 + 8, divisions by constants only */
        unsigned lo = (unsigned)(digits % 100000000ULL), hi = (unsigned)(digits / 100000000ULL);
        unsigned d4 = hi % 10000;
        o[0] = (char)('0' + hi / 10000);
        o[1] = '.';
        memcpy(o + 2, digit_pairs + 2 * (d4 / 100), 2);
        memcpy(o + 4, digit_pairs + 2 * (d4 % 100), 2);
        put_8(o + 6, lo);
        o += 14;
    } else {
        /* the first digit, then the others written in place after the point */
        *o++ = (char)('0' + (int)(digits / i10[prec]));
        if (prec > 0) {
            *o++ = '.';
            put_digits(o, digits % i10[prec], prec);
            o += prec;
        }
    }
    *o++ = 'E';
    *o++ = e < 0 ? '-' : '+';
    if (ae >= 100)
        *o++ = (char)('0' + ae / 100);
    *o++ = (char)('0' + (ae / 10) % 10);
    *o++ = (char)('0' + ae % 10);
    *o = '\0';
    return pad + n;
}
