/* LSCE benchmark: 102 FRFs x 2000 lines (102 responses, one reference, 12 modes), model orders
 * 2..100, then automatic selection and LSFD; prints the time per order and the total. The same
 * for pLSCF (orders 2..60, the scalar common denominator: m = 1). */
#include <complex.h>
#include <math.h>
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
    const size_t nf = 102, nl = 2000, nm = 12;
    ema_frf_set *s = NULL;
    if (ema_frf_set_alloc(&s, nl, nf, 0, NULL))
        return 1;
    s->f0_hz = 0;
    s->df_hz = 0.25;
    s->type = EMA_FRF_ACCELERANCE;
    uint64_t seed = 88172645463325252ULL;
    for (size_t i = 0; i < nf; i++) {
        s->resp_node[i] = (int)i + 1;
        s->ref_node[i] = 1;
        s->resp_dir[i] = s->ref_dir[i] = EMA_DIR_RADIAL;
        for (size_t k = 0; k < nl; k++) {
            double w = 2 * M_PI * ema_frf_set_freq(s, k);
            double complex h = 0;
            for (size_t r = 0; r < nm; r++) {
                double wn = 2 * M_PI * (30.0 + 37.3 * (double)r), z = 0.005 + 0.001 * (double)r;
                double complex lam = -z * wn + I * wn * sqrt(1 - z * z);
                double complex R = sin(0.31 * (double)(r + 1) * (double)(i + 1)) *
                                   sin(0.31 * (double)(r + 1)) / (2 * I * cimag(lam));
                h += R / (I * w - lam) + conj(R) / (I * w - conj(lam));
            }
            seed ^= seed << 13, seed ^= seed >> 7, seed ^= seed << 17;
            double u = (double)(seed >> 11) / 9007199254740992.0 - 0.5;
            s->h[k + i * nl] = -w * w * h * (1 + 0.003 * u);
        }
    }
    ema_modal_config cfg = ema_modal_config_default();
    cfg.order_min = 2;
    cfg.order_max = 100;
    double t0 = now_s();
    ema_stab_diagram *d = NULL;
    ema_error err;
    if (ema_lsce_poles(s, &cfg, &d, &err)) {
        fprintf(stderr, "bench_lsce: %s\n", err.detail);
        return 1;
    }
    double t1 = now_s();
    double complex *lam = NULL;
    size_t n = 0;
    ema_lsfd_result *fit = NULL;
    ema_mode_set *ms = NULL;
    if (ema_stab_select(d, NULL, &lam, &n, &err) ||
        ema_lsfd_fit(s, NULL, lam, n, 1, &fit, &err) || ema_modal_modes(s, fit, "lsce", &ms, &err)) {
        fprintf(stderr, "bench_lsce: %s\n", err.detail);
        return 1;
    }
    double t2 = now_s();
    printf("LSCE %zu FRFs x %zu lines, orders %d..%d (%zu orders): poles %.3f s (%.2f ms per "
           "order), selection + LSFD %.3f s, total %.3f s; %zu modes (model: %zu)\n",
           nf, nl, cfg.order_min, cfg.order_max, d->n_orders, t1 - t0,
           1e3 * (t1 - t0) / (double)d->n_orders, t2 - t1, t2 - t0, ms->n_modes, nm);
    ema_mode_set_free(ms);
    ema_lsfd_result_free(fit);
    free(lam);
    ema_stab_diagram_free(d);

    cfg.order_max = 60;
    t0 = now_s();
    if (ema_plscf_poles(s, &cfg, &d, &err)) {
        fprintf(stderr, "bench_lsce: pLSCF: %s\n", err.detail);
        return 1;
    }
    t1 = now_s();
    if (ema_stab_select(d, NULL, &lam, &n, &err) ||
        ema_lsfd_fit(s, NULL, lam, n, 1, &fit, &err) || ema_modal_modes(s, fit, "plscf", &ms, &err)) {
        fprintf(stderr, "bench_lsce: pLSCF: %s\n", err.detail);
        return 1;
    }
    t2 = now_s();
    double worst = 0;
    for (size_t r = 0; r < nm; r++) {
        double f = 30.0 + 37.3 * (double)r, best = INFINITY;
        for (size_t k = 0; k < ms->n_modes; k++)
            if (fabs(ms->modes[k].frequency_hz - f) < fabs(best))
                best = ms->modes[k].frequency_hz - f;
        if (fabs(best) / f > worst)
            worst = fabs(best) / f;
    }
    printf("pLSCF %zu FRFs x %zu lines, orders %d..%d (%zu orders): poles %.3f s (%.2f ms per "
           "order), selection + LSFD %.3f s, total %.3f s; %zu modes (model: %zu), worst "
           "frequency error %.4f %%\n",
           nf, nl, cfg.order_min, cfg.order_max, d->n_orders, t1 - t0,
           1e3 * (t1 - t0) / (double)d->n_orders, t2 - t1, t2 - t0, ms->n_modes, nm, 100 * worst);
    ema_mode_set_free(ms);
    ema_lsfd_result_free(fit);
    free(lam);
    ema_stab_diagram_free(d);
    ema_frf_set_free(s);
    return 0;
}
