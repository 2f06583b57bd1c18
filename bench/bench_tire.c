/* Speed of the tire model: the dense FD eigenproblem (N = 1000, 2000 DOF; target < 2 s), the DFT
 * path over the whole spectrum (N = 100000; target < 50 ms), and a modal-superposition FRF. */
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
    ema_tire_params p;
    ema_tire_params_default(&p);
    ema_error err;

    double t0 = now_s();
    ema_mode_set *ms;
    if (ema_tire_modes(&p, 1000, EMA_TIRE_SOLVER_DENSE, 10, &ms, &err) != EMA_OK) {
        fprintf(stderr, "bench_tire: dense: %s\n", err.detail);
        return 1;
    }
    double t_dense = now_s() - t0;
    printf("dense FD eigenproblem, N = 1000 (2000 DOF, all eigenpairs, dsyevd): %.3f s "
           "(target < 2 s); %zu modes kept, first %.4f Hz\n",
           t_dense, ms->n_modes, ms->modes[0].frequency_hz);
    ema_mode_set_free(ms);

    int N = 100000;
    double *fs = malloc(sizeof(double) * (size_t)(N / 2 + 1));
    double *fo = malloc(sizeof(double) * (size_t)(N / 2 + 1));
    if (!fs || !fo)
        return 1;
    int reps = 20;
    t0 = now_s();
    for (int r = 0; r < reps; r++)
        if (ema_tire_fd_spectrum(&p, N, fs, fo, &err) != EMA_OK) {
            fprintf(stderr, "bench_tire: spectrum: %s\n", err.detail);
            return 1;
        }
    double t_dft = (now_s() - t0) / reps;
    printf("DFT path, N = 100000 (200000 DOF, whole spectrum): %.3f ms (target < 50 ms); "
           "f_same[8] = %.4f Hz\n", 1e3 * t_dft, fs[8]);
    free(fs);
    free(fo);

    t0 = now_s();
    if (ema_tire_modes(&p, 1000, EMA_TIRE_SOLVER_DFT, 10, &ms, &err) != EMA_OK)
        return 1;
    printf("DFT path with shapes, N = 1000, n <= 10 (42 modes x 2000 DOF): %.3f ms\n",
           1e3 * (now_s() - t0));
    ema_mode_set_free(ms);

    ema_tire_fd *fd;
    if (ema_tire_fd_alloc(&p, 100, &fd, &err) != EMA_OK)
        return 1;
    double ex[3] = {0, 90, 180}, rs[2] = {0, 45};
    int side[2] = {0, 1};
    ema_tire_frf_config c;
    ema_tire_frf_config_default(&c);
    c.n_excite = 3;
    c.excite_deg = ex;
    c.n_resp = 2;
    c.resp_deg = rs;
    c.resp_sidewall = side;
    ema_frf_set *set;
    t0 = now_s();
    if (ema_tire_frf(fd, &c, &set, &err) != EMA_OK) {
        fprintf(stderr, "bench_tire: frf: %s\n", err.detail);
        return 1;
    }
    printf("modal-superposition FRFs, N = 100, 6 FRFs x %zu lines: %.3f ms\n", set->n_freq,
           1e3 * (now_s() - t0));
    ema_frf_set_free(set);
    c.method = EMA_TIRE_FRF_DIRECT;
    c.n_freq = 41;
    c.df_hz = 10;
    t0 = now_s();
    if (ema_tire_frf(fd, &c, &set, &err) != EMA_OK)
        return 1;
    printf("direct-solve FRFs, N = 100 (200 DOF, zgesv), 6 FRFs x 41 lines: %.3f ms\n",
           1e3 * (now_s() - t0));
    ema_frf_set_free(set);
    ema_tire_fd_free(fd);
    return 0;
}
