/* Benchmark of the diagnosis: all eight candidates (baseline and seven extensions, each with
 * genetic algorithm, bounded Levenberg-Marquardt with the model error updated, leave-one-mode-out
 * refits) and the paper's procedure on the 18-mode GL073A table. Target: under 2 s. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "ema.h"

static double now_s(clockid_t id)
{
    struct timespec t;
    clock_gettime(id, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(void)
{
    char path[1024];
    const char *dir = getenv("EMA_TEST_DATA");
    snprintf(path, sizeof path, "%s/tire/gl073a-measured-modes.csv", dir ? dir : "tests/data");
    ema_tire_measured *m;
    ema_error err;
    if (ema_tire_measured_read(path, &m, &err)) {
        fprintf(stderr, "bench_diagnose: %s\n", ema_error_detail(&err));
        return 1;
    }
    ema_diagnose_config cfg;
    ema_diagnose_config_default(&cfg);
    double best = 1e300, best_cpu = 1e300;
    const char *named = "?";
    for (int rep = 0; rep < 3; rep++) {
        ema_diagnose_result *r;
        double t0 = now_s(CLOCK_MONOTONIC), c0 = now_s(CLOCK_PROCESS_CPUTIME_ID);
        if (ema_diagnose_run(m, NULL, &cfg, &r, &err)) {
            fprintf(stderr, "bench_diagnose: %s\n", ema_error_detail(&err));
            return 1;
        }
        double t = now_s(CLOCK_MONOTONIC) - t0, tc = now_s(CLOCK_PROCESS_CPUTIME_ID) - c0;
        if (t < best)
            best = t;
        if (tc < best_cpu)
            best_cpu = tc;
        named = ema_tire_effect_name(r->cand[r->best].effect);
        ema_diagnose_result_free(r);
    }
    printf("diagnosis of 8 candidates and the paper's procedure on %zu modes: %.3f s of CPU, "
           "%.3f s elapsed (best of 3; target < 2 s), best = %s\n", m->n_modes, best_cpu, best,
           named);
    ema_tire_measured_free(m);
    return 0;
}
