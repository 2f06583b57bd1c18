/* Speed of the identification: a full genetic algorithm (20 x 300, the paper's settings) on the
 * measured GL073A table, alone and followed by the Levenberg-Marquardt refinement
 * (target < 100 ms per identification). */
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
    const char *root = getenv("EMA_TEST_DATA");
    char path[4096];
    snprintf(path, sizeof path, "%s/tire/gl073a-measured-modes.csv", root ? root : "tests/data");
    ema_error err;
    ema_tire_measured *m;
    if (ema_tire_measured_read(path, &m, &err) != EMA_OK) {
        fprintf(stderr, "bench_tire_fit: %s\n", err.detail);
        return 1;
    }
    ema_tire_params start;
    ema_tire_params_default(&start);
    const ema_tire_fit_method methods[2] = {EMA_TIRE_FIT_METHOD_GA, EMA_TIRE_FIT_METHOD_GA_LM};
    const char *names[2] = {"GA 20 x 300", "GA 20 x 300 + LM"};
    const int ranges[2][2] = {{3, 6}, {1, 10}};
    for (int k = 0; k < 2; k++)
        for (int i = 0; i < 2; i++) {
            ema_tire_fit_config cfg = ema_tire_fit_config_default();
            cfg.method = methods[i];
            cfg.use_n_min = ranges[k][0];
            cfg.use_n_max = ranges[k][1];
            int reps = 10;
            double obj = 0.0, t0 = now_s();
            size_t used = 0;
            for (int r = 0; r < reps; r++) {
                cfg.ga.seed = (uint64_t)r + 1;
                ema_tire_fit_result *res;
                if (ema_tire_fit_identify(m, &start, &cfg, &res, &err) != EMA_OK) {
                    fprintf(stderr, "bench_tire_fit: %s\n", err.detail);
                    return 1;
                }
                obj += res->objective / reps;
                used = res->n_used;
                ema_tire_fit_result_free(res);
            }
            double dt = (now_s() - t0) / reps;
            printf("%-17s use %d-%d (%2zu modes): %7.2f ms per identification (target < 100 ms), "
                   "mean objective %.4g over %d seeds\n",
                   names[i], ranges[k][0], ranges[k][1], used, 1e3 * dt, obj, reps);
        }
    ema_tire_measured_free(m);
    return 0;
}
