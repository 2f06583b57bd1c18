/* Shared helpers of the `ema` subcommands. */
#include <errno.h>
#include <math.h>
#include <fcntl.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "cli.h"

void cli_error(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "ema %s: ", cmd);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

int cli_fail(const char *cmd, const ema_error *err)
{
    const char *d = ema_error_detail(err);
    cli_error(cmd, "%s", d[0] ? d : ema_strerror(err ? err->status : EMA_EINTERNAL));
    return EXIT_RUNTIME;
}

void cli_prefix_error(ema_error *err, const char *file)
{
    char buf[sizeof err->detail];
    snprintf(buf, sizeof buf, "%s: %s", file,
             err->detail[0] ? err->detail : ema_strerror(err->status));
    memcpy(err->detail, buf, sizeof buf);
}

ema_status cli_read_frf_set(const char *cmd, const char *path, ema_frf_set **set, ema_error *err)
{
    ema_status st = ema_uff_read_frf_set(path, set, err);
    if (!st && (*set)->warning[0])
        cli_error(cmd, "%s: warning: %s", path, (*set)->warning);
    return st;
}

int cli_usage(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "ema %s: ", cmd);
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "\nTry 'ema %s --help'.\n", cmd);
    va_end(ap);
    return EXIT_USAGE;
}

#define MAX_OUTPUTS 64
static char tmp_names[MAX_OUTPUTS][4300];
static char out_names[MAX_OUTPUTS][4096];
static struct stat out_before[MAX_OUTPUTS]; /* the final path when registered */
static int out_existed[MAX_OUTPUTS];
static volatile sig_atomic_t n_tmp_names;
/* A folder whose "*.tmp.<pid>" files are all this run's (outputs named by the library, such as
 * the report's plots): opened once, listed with getdents64 in the handler. */
static int tmp_dir_fd = -1;
static char tmp_suffix[32];
static size_t tmp_suffix_len;

static size_t name_len(const char *s)
{
    size_t n = 0;
    while (s[n])
        n++;
    return n;
}

/* Remove every "*.tmp.<pid>" in the registered folder (async-signal-safe calls only). */
static void remove_dir_temporaries(void)
{
    if (tmp_dir_fd < 0)
        return;
    static char buf[8192];
    for (int round = 0; round < 8; round++) { /* removing shifts the listing: list again */
        int removed = 0;
        if (lseek(tmp_dir_fd, 0, SEEK_SET) != 0)
            return;
        for (;;) {
            long got = syscall(SYS_getdents64, tmp_dir_fd, buf, sizeof buf);
            if (got <= 0)
                break;
            for (long off = 0; off < got;) {
                struct dirent64_raw {
                    unsigned long long ino;
                    long long off;
                    unsigned short reclen;
                    unsigned char type;
                    char name[];
                } *d = (struct dirent64_raw *)(buf + off);
                size_t n = name_len(d->name);
                if (n > tmp_suffix_len &&
                    memcmp(d->name + n - tmp_suffix_len, tmp_suffix, tmp_suffix_len) == 0 &&
                    unlinkat(tmp_dir_fd, d->name, 0) == 0)
                    removed++;
                off += d->reclen;
            }
        }
        if (!removed)
            return;
    }
}

/* Remove the temporary files, and the outputs this run already put in place: a regular file at a
 * registered path that was not there, or was another file, when the path was registered. Only
 * async-signal-safe calls (stat, unlink). */
static void remove_outputs(void)
{
    remove_dir_temporaries();
    for (int i = 0; i < n_tmp_names; i++) {
        unlink(tmp_names[i]);
        struct stat now;
        if (stat(out_names[i], &now) == 0 && S_ISREG(now.st_mode) &&
            (!out_existed[i] || now.st_ino != out_before[i].st_ino ||
             now.st_dev != out_before[i].st_dev))
            unlink(out_names[i]);
    }
}

static void on_signal(int sig)
{
    remove_outputs();
    signal(sig, SIG_DFL);
    raise(sig);
}

void cli_discard_outputs(void)
{
    remove_outputs();
    n_tmp_names = 0;
}

static void install_handlers(void)
{
    static int installed;
    if (installed)
        return;
    installed = 1;
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);
}

void cli_register_temp_dir(const char *dir)
{
    if (!dir || tmp_dir_fd >= 0)
        return;
    tmp_dir_fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (tmp_dir_fd < 0)
        return;
    snprintf(tmp_suffix, sizeof tmp_suffix, ".tmp.%ld", (long)getpid());
    tmp_suffix_len = strlen(tmp_suffix);
    install_handlers();
}

void cli_register_output(const char *path)
{
    if (!path || strcmp(path, "-") == 0 || n_tmp_names >= MAX_OUTPUTS)
        return;
    install_handlers();
    int i = n_tmp_names;
    ema_outfile_tmp_name(tmp_names[i], sizeof tmp_names[0], path, (long)getpid());
    snprintf(out_names[i], sizeof out_names[0], "%s", path);
    out_existed[i] = stat(path, &out_before[i]) == 0;
    n_tmp_names = i + 1;
}

int cli_progress_enabled(int quiet)
{
    return !quiet && isatty(2);
}

void cli_progress(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "\r\033[K%s: ", cmd);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fflush(stderr);
}

void cli_progress_done(void)
{
    fputs("\r\033[K", stderr);
    fflush(stderr);
}

int cli_parse_double(const char *s, double *out)
{
    char *end;
    double v = strtod(s, &end);
    if (end == s || *end || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

int cli_parse_range(const char *s, double *lo, double *hi)
{
    char *end;
    errno = 0;
    *lo = strtod(s, &end);
    if (end == s || *end != ':')
        return -1;
    const char *t = end + 1;
    *hi = strtod(t, &end);
    if (end == t || *end || errno)
        return -1;
    return 0;
}

int cli_parse_list(const char *s, double *out, int cap)
{
    int n = 0;
    const char *p = s;
    while (*p) {
        char *end;
        double v = strtod(p, &end);
        if (end == p || n >= cap)
            return -1;
        out[n++] = v;
        if (*end == ',')
            end++;
        else if (*end)
            return -1;
        p = end;
    }
    return n;
}

FILE *cli_open_input(const char *cmd, const char *path)
{
    if (strcmp(path, "-") == 0)
        return stdin;
    FILE *fp = fopen(path, "rb");
    if (!fp)
        cli_error(cmd, "%s: cannot open: %s", path, strerror(errno));
    return fp;
}
