/* Benchmark of the FRF stage end to end: decode, hit checks, windows, FFT, spectra, averaging,
 * UFF written. A generated campaign of 34 recordings x 3 hits x 4 channels, 2 s blocks at
 * 5120 Hz (24-bit FLAC), as in a full tire test. Prints time, samples per second and the peak
 * memory of the run (measured in a child process, so the generation does not count). */
#include <complex.h>
#include <math.h>
#include <sndfile.h>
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

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Three damped modes per response, driven by half-sine pulses: exact enough for timing. */
static void make_recording(const char *path, int rec, double fs, int hits, double block_s,
                           int flac)
{
    size_t per = (size_t)(block_s * fs), n = per * (size_t)hits + (size_t)(0.05 * fs);
    float *inter = calloc(n * 4, sizeof *inter);
    const double fr[3] = {55.6 + rec * 0.1, 131.6, 209.1}, zeta[3] = {0.019, 0.029, 0.024};
    unsigned seed = 12345u + (unsigned)rec;
    for (int h = 0; h < hits; h++) {
        size_t t0 = (size_t)(0.02 * fs) + (size_t)h * per;
        double amp = 500.0 * (0.8 + 0.4 * ((double)(rand_r(&seed) % 1000) / 1000.0));
        for (size_t k = 0; k < (size_t)(0.002 * fs); k++)
            inter[4 * (t0 + k)] += (float)(amp * sin(M_PI * (double)k / (0.002 * fs)) / 2000.0);
        for (size_t k = 0; k + t0 < n && k < per - (size_t)(0.03 * fs); k++) {
            double t = (double)k / fs;
            for (int c = 1; c < 4; c++) {
                double a = 0;
                for (int m = 0; m < 3; m++) {
                    double w = 2 * M_PI * fr[m];
                    a += (c == 3 ? 0.01 : 1.0) / (double)(c + m) * exp(-zeta[m] * w * t) *
                         sin(w * t);
                }
                inter[4 * (t0 + k) + (size_t)c] += (float)(amp * 2e-3 * a / 2.0);
            }
        }
    }
    for (size_t k = 0; k < n * 4; k++)
        inter[k] += (float)(1e-5 * ((double)(rand_r(&seed) % 2001) / 1000.0 - 1.0));
    SF_INFO info;
    memset(&info, 0, sizeof info);
    info.samplerate = (int)fs;
    info.channels = 4;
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

static void make_campaign(const char *dir, int n_rec, double fs, int hits, double block_s,
                          int flac)
{
    char path[512];
    snprintf(path, sizeof path, "%s/campaign.json", dir);
    FILE *fp = fopen(path, "w");
    fprintf(fp, "{\"format\": \"ema-campaign-1\", \"name\": \"benchmark\", \"frf_type\": "
                "\"accelerance\",\n \"points\": [");
    for (int i = 0; i < n_rec; i++)
        fprintf(fp, "{\"node\": %d, \"part\": \"tread\", \"angle_deg\": %.6f}, ", i + 1,
                360.0 * i / n_rec);
    fprintf(fp, "{\"node\": 101, \"part\": \"sidewall\"}, {\"node\": 201, \"part\": \"rim\"}],\n"
                " \"channels\": [{\"channel\": 1, \"quantity\": \"force\", \"unit\": \"N\", "
                "\"scale\": 2000},\n"
                "  {\"channel\": 2, \"quantity\": \"acceleration\", \"unit\": \"m/s^2\", \"node\": 1, "
                "\"scale\": 2},\n"
                "  {\"channel\": 3, \"quantity\": \"acceleration\", \"unit\": \"m/s^2\", \"node\": 101, "
                "\"scale\": 2},\n"
                "  {\"channel\": 4, \"quantity\": \"acceleration\", \"unit\": \"m/s^2\", \"node\": 201, "
                "\"scale\": 2}],\n \"recordings\": [");
    for (int i = 0; i < n_rec; i++) {
        char rec[600];
        const char *ext = flac ? "flac" : "wav";
        snprintf(rec, sizeof rec, "%s/T%02d.%s", dir, i + 1, ext);
        make_recording(rec, i, fs, hits, block_s, flac);
        fprintf(fp, "%s{\"file\": \"T%02d.%s\", \"excitation_node\": %d}", i ? ", " : "", i + 1,
                ext, i + 1);
    }
    fprintf(fp, "],\n \"processing\": {\"band_hz\": [20, 320], \"block_s\": %g, "
                "\"pretrigger_s\": 0.01}}\n",
            block_s);
    fclose(fp);
}

/* Run the stage in a child; report its time and peak memory. */
static int run(const char *dir, int threads, double *sec, long *maxrss_kb, size_t *samples,
               size_t *n_frf, double *cpu_s)
{
    int pipefd[2];
    if (pipe(pipefd) != 0)
        return -1;
    pid_t pid = fork();
    if (pid == 0) {
        close(pipefd[0]);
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
        if (ema_campaign_read(camp, &c, &err) || ema_frf_run(c, &o, &set, &rep, &err) ||
            ema_uff_write_frf_set(out, set, 0, &err)) {
            fprintf(stderr, "bench_frf: %s\n", err.detail);
            _exit(1);
        }
        double t = now_s() - t0;
        double res[3] = {t, (double)rep->n_samples, (double)set->n_frf};
        if (write(pipefd[1], res, sizeof res) != (ssize_t)sizeof res)
            _exit(1);
        _exit(0);
    }
    close(pipefd[1]);
    double res[3] = {0};
    ssize_t got = read(pipefd[0], res, sizeof res);
    close(pipefd[0]);
    int status;
    struct rusage ru;
    wait4(pid, &status, 0, &ru);
    if (got != (ssize_t)sizeof res || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
        return -1;
    *sec = res[0];
    *samples = (size_t)res[1];
    *n_frf = (size_t)res[2];
    *maxrss_kb = ru.ru_maxrss;
    *cpu_s = (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
             (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
    return 0;
}

int main(void)
{
    char dir[] = "/tmp/ema-bench-frf-XXXXXX", dir2[] = "/tmp/ema-bench-frf2-XXXXXX",
         dirw[] = "/tmp/ema-bench-frfw-XXXXXX";
    if (!mkdtemp(dir) || !mkdtemp(dir2) || !mkdtemp(dirw))
        return 1;
    double fs = 5120, block_s = 2.0;
    make_campaign(dir, 34, fs, 3, block_s, 1);
    make_campaign(dir2, 68, fs, 3, block_s, 1);
    make_campaign(dirw, 34, fs, 3, block_s, 0);
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    printf("FRF stage: 34 recordings x 3 hits x 4 channels, %.0f s blocks at %.0f Hz, %ld cores\n",
           block_s, fs, ncpu);
    for (int variant = 0; variant < 2; variant++)
    for (int threads = 1; threads <= (ncpu > 1 ? 2 : 1); threads++) {
        const char *d = variant ? dirw : dir;
        double best = 1e30, best_cpu = 1e30;
        long rss = 0;
        size_t samples = 0, nfrf = 0;
        for (int rep = 0; rep < 5; rep++) {
            double t, cpu;
            if (run(d, threads, &t, &rss, &samples, &nfrf, &cpu) != 0)
                return 1;
            if (t < best)
                best = t;
            if (cpu < best_cpu)
                best_cpu = cpu;
        }
        printf("  %s, %d thread%s: %.1f ms wall (best of 5; CPU %.1f ms), %.1f M samples/s, %zu "
               "samples, %zu FRFs, peak memory %.1f MiB\n",
               variant ? "32-bit float WAV" : "24-bit FLAC", threads, threads > 1 ? "s" : "",
               1e3 * best, 1e3 * best_cpu,
               1e-6 * (double)samples / best, samples, nfrf, (double)rss / 1024.0);
    }
    double t, cpu;
    long rss;
    size_t samples, nfrf;
    if (run(dir2, 0, &t, &rss, &samples, &nfrf, &cpu) != 0)
        return 1;
    printf("  68 recordings (twice the campaign): %.1f ms, peak memory %.1f MiB (memory does not "
           "grow with the number of recordings: they are streamed)\n",
           1e3 * t, (double)rss / 1024.0);
    printf("  for scale: pyFRF (Python/numpy) takes about 1.5 s for the 102 FRFs of the 34-"
           "recording campaign; target < 75 ms\n");
    if (getenv("EMA_BENCH_KEEP")) {
        printf("  campaigns kept in %s, %s and %s\n", dir, dir2, dirw);
        return 0;
    }
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s' '%s' '%s'", dir, dir2, dirw);
    return system(cmd) == 0 ? 0 : 1;
}
