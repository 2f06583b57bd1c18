/* Atomic output files, the FFTW planner lock and direction names. */
#include <errno.h>
#include <math.h>
#include <pthread.h>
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

/* Write the decimal digits of x (< 10^ndig) as exactly ndig characters, zero-padded. */
static void put_digits(char *dst, unsigned long long x, int ndig)
{
    /* two halves in 32-bit arithmetic: divisions by constants become multiplications */
    if (ndig > 8) {
        unsigned lo = (unsigned)(x % 100000000ULL);
        unsigned long long hi = x / 100000000ULL;
        put_digits(dst, hi, ndig - 8);
        dst += ndig - 8;
        for (int i = 7; i >= 0; i--) {
            dst[i] = (char)('0' + lo % 10);
            lo /= 10;
        }
        return;
    }
    unsigned v = (unsigned)x;
    for (int i = ndig - 1; i >= 0; i--) {
        dst[i] = (char)('0' + v % 10);
        v /= 10;
    }
}

int ema_format_e(char *buf, size_t cap, double v, int width, int prec)
{
    static const double p10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,
                                 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18};
    double a = fabs(v);
    if (!isfinite(v) || prec < 0 || prec > 14 || (a != 0 && (a < 1e-280 || a > 1e280)))
        return snprintf(buf, cap, "%*.*E", width, prec, v);
    unsigned long long digits = 0;
    int e = 0;
    if (a != 0) {
        /* decimal exponent from the binary one (exact to within one), then corrected */
        int b2;
        frexp(a, &b2);
        e = (int)floor((double)(b2 - 1) * 0.30102999566398120);
        for (int tries = 0; tries < 4; tries++) {
            int k = prec - e; /* digits = round(a * 10^k) */
            double s = a;
            if (k >= 0) {
                while (k > 18)
                    s *= 1e18, k -= 18;
                s *= p10[k];
            } else {
                int q = -k;
                while (q > 18)
                    s /= 1e18, q -= 18;
                s /= p10[q];
            }
            digits = (unsigned long long)llround(s);
            if (digits >= (unsigned long long)p10[prec + 1])
                e++;
            else if (digits < (unsigned long long)p10[prec])
                e--;
            else
                break;
        }
    }
    char tmp[48];
    int n = 0;
    if (v < 0 || (v == 0 && signbit(v)))
        tmp[n++] = '-';
    char dig[24];
    put_digits(dig, digits, prec + 1);
    tmp[n++] = dig[0];
    if (prec > 0) {
        tmp[n++] = '.';
        memcpy(tmp + n, dig + 1, (size_t)prec);
        n += prec;
    }
    tmp[n++] = 'E';
    tmp[n++] = e < 0 ? '-' : '+';
    int ae = e < 0 ? -e : e;
    if (ae >= 100)
        tmp[n++] = (char)('0' + ae / 100);
    tmp[n++] = (char)('0' + (ae / 10) % 10);
    tmp[n++] = (char)('0' + ae % 10);
    int pad = width > n ? width - n : 0;
    if ((size_t)(pad + n) + 1 > cap)
        return snprintf(buf, cap, "%*.*E", width, prec, v);
    memset(buf, ' ', (size_t)pad);
    memcpy(buf + pad, tmp, (size_t)n);
    buf[pad + n] = '\0';
    return pad + n;
}
