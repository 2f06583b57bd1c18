/* Benchmark of the FRF stage end to end (campaign read, decode, hit detection and checks, windows,
 * FFTs, spectra, averaging, UFF written) against its floor measured in the same run: reading every
 * sample of the campaign with libsndfile and taking the real FFT of every block with the same
 * plans, nothing else.
 *
 * The reference campaign is a full tire test: 34 recordings of 7.5 s, hits every 2.5 s (three per
 * recording), 4 channels (force, tread, sidewall, rim), 5120 Hz, as 32-bit float WAV (21 MB) and
 * as 24-bit FLAC, with no processing block (every setting at its default; EMA_BENCH_PROCESSING
 * set to a JSON object makes it the campaign's processing block). Each configuration runs in a
 * child process, best of 5; the load average of the machine is printed with it. EMA_BENCH_KEEP
 * keeps the campaigns. For instruction counts (valgrind --tool=callgrind), EMA_BENCH_PROFILE=DIR
 * runs the stage (EMA_BENCH_WHAT=stage, the default), the run without writing the UFF (=run),
 * or the floor (=floor, after a run that lists the blocks) once on a kept campaign in DIR (float
 * WAV or FLAC), in this process, with one thread. */
#include <complex.h>
#include <math.h>
#include <pthread.h>
#include <sndfile.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "ema/campaign.h"
#include "ema/frf.h"
#include "ema/uff.h"
#include "fftw_private.h"

#define N_REC 34
#define N_HITS 3
#define N_CH 4
#define FS_HZ 5120.0
#define HIT_PERIOD_S 2.5
#define FIRST_HIT_S 0.2
#define REC_S 7.5

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Three damped modes per response driven by 2 ms half-sine pulses, plus noise: what matters for
 * timing is the size and layout of the data, not its exactness. */
static void make_recording(const char *path, int rec, int flac)
{
    size_t n = (size_t)(REC_S * FS_HZ);
    float *inter = calloc(n * N_CH, sizeof *inter);
    const double fr[3] = {55.6 + rec * 0.1, 131.6, 209.1}, zeta[3] = {0.019, 0.029, 0.024};
    unsigned seed = 12345u + (unsigned)rec;
    size_t np = (size_t)(0.002 * FS_HZ);
    for (int h = 0; h < N_HITS; h++) {
        size_t t0 = (size_t)((FIRST_HIT_S + HIT_PERIOD_S * h) * FS_HZ);
        double amp = 500.0 * (0.8 + 0.4 * ((double)(rand_r(&seed) % 1000) / 1000.0));
        for (size_t k = 0; k < np; k++)
            inter[N_CH * (t0 + k)] += (float)(amp * sin(M_PI * (double)k / (double)np) / 2000.0);
        for (size_t k = 0; k + t0 < n; k++) {
            double t = (double)k / FS_HZ;
            for (int c = 1; c < N_CH; c++) {
                double a = 0;
                for (int m = 0; m < 3; m++) {
                    double w = 2 * M_PI * fr[m];
                    a += (c == 3 ? 0.01 : 1.0) / (double)(c + m) * exp(-zeta[m] * w * t) *
                         sin(w * t);
                }
                inter[N_CH * (t0 + k) + (size_t)c] += (float)(amp * 2e-3 * a / 2.0);
            }
        }
    }
    for (size_t k = 0; k < n * N_CH; k++)
        inter[k] += (float)(1e-5 * ((double)(rand_r(&seed) % 2001) / 1000.0 - 1.0));
    SF_INFO info;
    memset(&info, 0, sizeof info);
    info.samplerate = (int)FS_HZ;
    info.channels = N_CH;
    info.format = flac ? SF_FORMAT_FLAC | SF_FORMAT_PCM_24 : SF_FORMAT_WAV | SF_FORMAT_FLOAT;
    SNDFILE *sf = sf_open(path, SFM_WRITE, &info);
    if (!sf) {
        fprintf(stderr, "bench_frf: %s: %s\n", path, sf_strerror(NULL));
        exit(1);
    }
    sf_writef_float(sf, inter, (sf_count_t)n);
    sf_close(sf);
    free(inter);
}

static void make_campaign(const char *dir, int flac)
{
    char path[512];
    snprintf(path, sizeof path, "%s/campaign.json", dir);
    FILE *fp = fopen(path, "w");
    if (!fp)
        exit(1);
    fprintf(fp, "{\"format\": \"ema-campaign-1\", \"name\": \"benchmark\", \"frf_type\": "
                "\"accelerance\",\n \"points\": [");
    for (int i = 0; i < N_REC; i++)
        fprintf(fp, "{\"node\": %d, \"part\": \"tread\", \"angle_deg\": %.6f}, ", i + 1,
                360.0 * i / N_REC);
    fprintf(fp, "{\"node\": 101, \"part\": \"sidewall\"}, {\"node\": 201, \"part\": \"rim\"}],\n"
                " \"channels\": [{\"channel\": 1, \"quantity\": \"force\", \"unit\": \"N\", "
                "\"scale\": 2000},\n"
                "  {\"channel\": 2, \"quantity\": \"acceleration\", \"unit\": \"m/s^2\", \"node\": 1, "
                "\"scale\": 2},\n"
                "  {\"channel\": 3, \"quantity\": \"acceleration\", \"unit\": \"m/s^2\", \"node\": 101, "
                "\"scale\": 2},\n"
                "  {\"channel\": 4, \"quantity\": \"acceleration\", \"unit\": \"m/s^2\", \"node\": 201, "
                "\"scale\": 2}],\n \"recordings\": [");
    for (int i = 0; i < N_REC; i++) {
        char rec[600];
        const char *ext = flac ? "flac" : "wav";
        snprintf(rec, sizeof rec, "%s/T%02d.%s", dir, i + 1, ext);
        make_recording(rec, i, flac);
        fprintf(fp, "%s{\"file\": \"T%02d.%s\", \"excitation_node\": %d}", i ? ", " : "", i + 1,
                ext, i + 1);
    }
    const char *pr = getenv("EMA_BENCH_PROCESSING");
    if (pr)
        fprintf(fp, "], \"processing\": %s}\n", pr);
    else
        fprintf(fp, "]}\n");
    fclose(fp);
}

/* What a run measured, passed from the child through a pipe. */
typedef struct {
    double wall_s, run_s, cpu_s;
    double n_samples, n_frf, n_lines, block_len, n_blocks;
    long maxrss_kb;
} result;

/* The blocks of the stage's run, so that the floor transforms exactly those. */
typedef struct {
    size_t block_len;
    size_t n;
    size_t rec[N_REC * 64], start[N_REC * 64], lead[N_REC * 64];
} block_list;

/* binary: 0 ASCII UFF, 1 58b, -1 no output written */
static int stage(const char *dir, int threads, int binary, block_list *bl, result *res)
{
    char camp[512], out[512];
    snprintf(camp, sizeof camp, "%s/campaign.json", dir);
    snprintf(out, sizeof out, "%s/FRF.uff", dir);
    double t0 = now_s();
    ema_campaign *c;
    ema_error err;
    ema_frf_set *set;
    ema_frf_report *rep;
    ema_frf_run_options o;
    ema_frf_run_options_default(&o);
    o.n_threads = threads;
    if (ema_campaign_read(camp, &c, &err) || ema_frf_run(c, &o, &set, &rep, &err)) {
        fprintf(stderr, "bench_frf: %s\n", err.detail);
        return -1;
    }
    double t1 = now_s();
    if (binary >= 0 && ema_uff_write_frf_set(out, set, binary, &err)) {
        fprintf(stderr, "bench_frf: %s\n", err.detail);
        return -1;
    }
    res->wall_s = now_s() - t0;
    res->run_s = t1 - t0;
    res->n_samples = (double)rep->n_samples;
    res->n_frf = (double)set->n_frf;
    res->n_lines = (double)set->n_freq;
    res->block_len = llround(rep->block_s * rep->fs_hz);
    res->n_blocks = 0;
    if (bl) {
        bl->block_len = (size_t)res->block_len;
        bl->n = 0;
    }
    for (size_t i = 0; i < rep->n_recordings; i++)
        for (size_t h = 0; h < rep->recordings[i].n_hits; h++) {
            const ema_hit *hit = &rep->recordings[i].hits[h];
            if (hit->verdict != EMA_HIT_OK)
                continue;
            res->n_blocks += 1;
            if (bl && bl->n < sizeof bl->rec / sizeof bl->rec[0]) {
                bl->rec[bl->n] = i;
                bl->start[bl->n] = hit->block_start;
                bl->lead[bl->n] = hit->lead_zeros;
                bl->n++;
            }
        }
    ema_frf_set_free(set);
    ema_frf_report_free(rep);
    ema_campaign_free(c);
    return 0;
}

/* ---- the floor: read every sample, FFT every block ------------------------------------------ */

typedef struct {
    const char *dir;
    const char *ext;
    const block_list *bl;
    atomic_int next;
    double sink;
    pthread_mutex_t lock;
    fftw_plan plan;          /* one r2c plan of the block length, shared as the stage shares it */
} floor_ctx;

static void *floor_worker(void *arg)
{
    floor_ctx *x = arg;
    size_t L = x->bl->block_len, cap = 0;
    double *buf = NULL;
    double *in = fftw_alloc_real(L);
    fftw_complex *out = fftw_alloc_complex(L / 2 + 1);
    double sink = 0;
    for (;;) {
        int i = atomic_fetch_add(&x->next, 1);
        if (i >= N_REC)
            break;
        char path[700];
        snprintf(path, sizeof path, "%s/T%02d.%s", x->dir, i + 1, x->ext);
        SF_INFO info;
        memset(&info, 0, sizeof info);
        SNDFILE *sf = sf_open(path, SFM_READ, &info);
        if (!sf)
            exit(1);
        size_t nch = (size_t)info.channels, need = (size_t)info.frames * nch;
        if (need > cap) {
            free(buf);
            buf = malloc(need * sizeof *buf);
            cap = need;
        }
        size_t n = 0;
        sf_count_t got;
        while (n < (size_t)info.frames &&
               (got = sf_readf_double(sf, buf + n * nch, (sf_count_t)((size_t)info.frames - n))) > 0)
            n += (size_t)got;
        sf_close(sf);
        for (size_t b = 0; b < x->bl->n; b++) {
            if (x->bl->rec[b] != (size_t)i)
                continue;
            size_t s = x->bl->start[b], lz = x->bl->lead[b];
            for (size_t c = 0; c < nch; c++) {
                for (size_t k = 0; k < lz; k++)
                    in[k] = 0;
                for (size_t k = lz; k < L; k++)
                    in[k] = s + k - lz < n ? buf[(s + k - lz) * nch + c] : 0.0;
                fftw_execute_dft_r2c(x->plan, in, out);
                sink += creal(out[L / 4]);
            }
        }
    }
    fftw_free(in);
    fftw_free(out);
    free(buf);
    pthread_mutex_lock(&x->lock);
    x->sink += sink;
    pthread_mutex_unlock(&x->lock);
    return NULL;
}

static int floor_run(const char *dir, const char *ext, int threads, const block_list *bl,
                     result *res)
{
    floor_ctx x = {dir, ext, bl, 0, 0.0, PTHREAD_MUTEX_INITIALIZER, NULL};
    double t0 = now_s();
    double *in = fftw_alloc_real(bl->block_len);
    fftw_complex *out = fftw_alloc_complex(bl->block_len / 2 + 1);
    x.plan = fftw_plan_dft_r2c_1d((int)bl->block_len, in, out, FFTW_ESTIMATE);
    fftw_free(in);
    fftw_free(out);
    pthread_t th[8];
    for (int t = 1; t < threads; t++)
        pthread_create(&th[t], NULL, floor_worker, &x);
    floor_worker(&x);
    for (int t = 1; t < threads; t++)
        pthread_join(th[t], NULL);
    res->wall_s = now_s() - t0;
    res->run_s = res->wall_s;
    fftw_destroy_plan(x.plan);
    return isfinite(x.sink) ? 0 : -1;
}

/* Run the stage (what = 0, 1: binary UFF) or the floor (what = 2) in a child. */
static int measure(const char *dir, const char *ext, int threads, int what, block_list *bl,
                   result *res)
{
    int pipefd[2];
    if (pipe(pipefd) != 0)
        return -1;
    pid_t pid = fork();
    if (pid == 0) {
        close(pipefd[0]);
        result r;
        memset(&r, 0, sizeof r);
        int rc = what == 2 ? floor_run(dir, ext, threads, bl, &r)
                           : stage(dir, threads, what, NULL, &r);
        if (rc != 0 || write(pipefd[1], &r, sizeof r) != (ssize_t)sizeof r)
            _exit(1);
        _exit(0);
    }
    close(pipefd[1]);
    ssize_t got = read(pipefd[0], res, sizeof *res);
    close(pipefd[0]);
    int status;
    struct rusage ru;
    wait4(pid, &status, 0, &ru);
    if (got != (ssize_t)sizeof *res || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
        return -1;
    res->maxrss_kb = ru.ru_maxrss;
    res->cpu_s = (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
                 (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
    return 0;
}

/* Best of reps: the shortest wall time (with its figures) and, separately, the least CPU time
 * (user + system of the child: on a machine shared with other work it varies less). */
static int best_of(int reps, const char *dir, const char *ext, int threads, int what,
                   block_list *bl, result *best)
{
    best->wall_s = 1e30;
    double cpu = 1e30;
    for (int r = 0; r < reps; r++) {
        result x;
        if (measure(dir, ext, threads, what, bl, &x) != 0)
            return -1;
        if (x.wall_s < best->wall_s)
            *best = x;
        if (x.cpu_s < cpu)
            cpu = x.cpu_s;
    }
    best->cpu_s = cpu;
    return 0;
}

static double loadavg(void)
{
    double l[1] = {NAN};
    return getloadavg(l, 1) == 1 ? l[0] : NAN;
}

/* One run in this process, for a profiler. */
static int profile(const char *dir)
{
    const char *what = getenv("EMA_BENCH_WHAT");
    block_list *bl = calloc(1, sizeof *bl);
    result r;
    int floor_only = what && strcmp(what, "floor") == 0;
    if (!bl || stage(dir, 1, floor_only || (what && strcmp(what, "run") == 0) ? -1 : 0, bl, &r))
        return 1;
    if (floor_only) {
        result f;
        char flac[600];
        snprintf(flac, sizeof flac, "%s/T01.flac", dir);
        floor_run(dir, access(flac, R_OK) == 0 ? "flac" : "wav", 1, bl, &f);
    }
    free(bl);
    return 0;
}

int main(void)
{
    if (getenv("EMA_BENCH_PROFILE"))
        return profile(getenv("EMA_BENCH_PROFILE"));
    char dirf[] = "/tmp/ema-bench-frf-XXXXXX", dirw[] = "/tmp/ema-bench-frfw-XXXXXX";
    if (!mkdtemp(dirf) || !mkdtemp(dirw))
        return 1;
    make_campaign(dirw, 0);
    make_campaign(dirf, 1);
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    int max_threads = ncpu > 1 ? 2 : 1;
    printf("FRF stage: %d recordings x %d hits (every %.1f s) x %d channels at %.0f Hz, no "
           "processing block; %ld cores, load average %.2f\n",
           N_REC, N_HITS, HIT_PERIOD_S, N_CH, FS_HZ, ncpu, loadavg());
    printf("stage = campaign read + ema_frf_run + UFF written; floor = libsndfile reads every "
           "sample (sf_readf_double) + one r2c FFT per block and channel, one FFTW_ESTIMATE plan "
           "of the stage's block length made and shared as the stage does; best of 5\n");
    int rc = 0;
    for (int variant = 0; variant < 2 && !rc; variant++) {
        const char *d = variant ? dirf : dirw, *ext = variant ? "flac" : "wav";
        block_list *bl = calloc(1, sizeof *bl);
        result first;
        if (!bl || stage(d, 1, 1, bl, &first) != 0) {
            rc = 1;
            break;
        }
        printf("%s: %.0f samples, %zu blocks of %zu frames (line spacing %.4g Hz), %.0f FRFs x "
               "%.0f lines\n",
               variant ? "24-bit FLAC" : "32-bit float WAV", first.n_samples, bl->n,
               bl->block_len, FS_HZ / (double)bl->block_len, first.n_frf, first.n_lines);
        for (int threads = 1; threads <= max_threads; threads++) {
            result st, sb, fl;
            if (best_of(5, d, ext, threads, 0, bl, &st) || best_of(5, d, ext, threads, 1, bl, &sb) ||
                best_of(5, d, ext, threads, 2, bl, &fl)) {
                rc = 1;
                break;
            }
            printf("  %d thread%s: wall: stage %.1f ms (ema_frf_run %.1f ms, ASCII UFF %.1f ms; "
                   "with 58b %.1f ms), floor %.1f ms, ratio %.2f (58b %.2f); CPU (user + system): "
                   "stage %.1f ms (58b %.1f), floor %.1f ms, ratio %.2f (58b %.2f); %.1f M "
                   "samples/s, peak memory %.1f MiB; load %.2f\n",
                   threads, threads > 1 ? "s" : " ", 1e3 * st.wall_s, 1e3 * st.run_s,
                   1e3 * (st.wall_s - st.run_s), 1e3 * sb.wall_s, 1e3 * fl.wall_s,
                   st.wall_s / fl.wall_s, sb.wall_s / fl.wall_s, 1e3 * st.cpu_s, 1e3 * sb.cpu_s,
                   1e3 * fl.cpu_s, st.cpu_s / fl.cpu_s, sb.cpu_s / fl.cpu_s,
                   1e-6 * st.n_samples / st.wall_s, (double)st.maxrss_kb / 1024.0, loadavg());
        }
        free(bl);
    }
    printf("for scale: pyFRF (Python/numpy) took 0.54 s for the FRFs of the float WAV campaign "
           "on a 2-core machine like this one (not run here)\n");
    if (getenv("EMA_BENCH_KEEP")) {
        printf("campaigns kept in %s and %s\n", dirw, dirf);
        return rc;
    }
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s' '%s'", dirw, dirf);
    return system(cmd) == 0 ? rc : 1;
}
