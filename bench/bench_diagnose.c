/* Benchmark of the diagnosis: all eight candidates (baseline and seven extensions, each with
 * genetic algorithm, Levenberg-Marquardt and leave-one-mode-out refits) on the 18-mode GL073A
 * table. Target: under 2 s. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "ema.h"

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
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
    double best = 1e300;
    const char *named = "?";
    for (int rep = 0; rep < 3; rep++) {
        ema_diagnose_result *r;
        double t0 = now_s();
        if (ema_diagnose_run(m, NULL, &cfg, &r, &err)) {
            fprintf(stderr, "bench_diagnose: %s\n", ema_error_detail(&err));
            return 1;
        }
        double t = now_s() - t0;
        if (t < best)
            best = t;
        named = ema_tire_effect_name(r->cand[r->best].effect);
        ema_diagnose_result_free(r);
    }
    printf("diagnosis of 8 candidates on %zu modes: %.3f s (best of 3; target < 2 s), best = %s\n",
           m->n_modes, best, named);
    ema_tire_measured_free(m);
    return best < 2.0 ? 0 : 1;
}
