/* LSCE benchmark: 102 FRFs x 2000 lines (102 responses, one reference, 12 modes), model orders
 * 2..100, then automatic selection and LSFD; prints the time per order and the total. The same
 * for pLSCF (orders 2..60, the scalar common denominator: m = 1), and pLSCF per circumferential
 * wavenumber on a ring of 34 points. */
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

/* Identification per wavenumber: a ring of 34 hammer points x 3 responses (102 FRFs) x 2000
 * lines, two families of 12 wavenumbers each (24 modes, the same-direction n = 8..11 within
 * 0.3 % of each other), pLSCF orders 2..60 in each harmonic. */
static int bench_wavenumber(void)
{
    const size_t N = 34, nfix = 3, nl = 2000;
    ema_frf_set *s = NULL;
    if (ema_frf_set_alloc(&s, nl, N * nfix, 0, NULL))
        return 1;
    s->f0_hz = 0;
    s->df_hz = 0.25;
    s->type = EMA_FRF_ACCELERANCE;
    ema_point pts[34 + 3];
    for (size_t k = 0; k < N + nfix; k++) {
        ema_point *p = &pts[k];
        snprintf(p->label, sizeof p->label, "P%zu", k);
        p->direction = EMA_DIR_RADIAL;
        p->node = k < N ? (int)k + 1 : 100 + (int)(k - N);
        snprintf(p->part, sizeof p->part, "%s", k < N || k == N + 2 ? "tread" : "sidewall");
        p->angle_deg = k < N ? 360.0 * (double)k / (double)N : k == N + 2 ? 90.0 : 0.0;
    }
    ema_frf_set_set_points(s, pts, N + nfix, NULL);
    uint64_t seed = 88172645463325252ULL;
    for (size_t k = 0; k < N; k++)
        for (size_t f = 0; f < nfix; f++) {
            size_t i = f + nfix * k;
            s->ref_node[i] = (int)k + 1;
            s->resp_node[i] = 100 + (int)f;
            s->resp_dir[i] = s->ref_dir[i] = EMA_DIR_RADIAL;
            double thk = 2 * M_PI * (double)k / (double)N;
            double thf = f == 2 ? M_PI / 2 : 0;
            for (size_t l = 0; l < nl; l++) {
                double w = 2 * M_PI * ema_frf_set_freq(s, l);
                double complex h = 0;
                for (int fam = 0; fam < 2; fam++)
                    for (int n = 0; n < 12; n++) {
                        double fr = fam ? 190 + 0.9 * n * n : 50 + 120 * (1 - exp(-0.25 * n));
                        double wn = 2 * M_PI * fr, z = 0.015 + 0.001 * n;
                        double complex lam = -z * wn + I * wn * sqrt(1 - z * z);
                        double side = fam ? -2.0 : 0.6 + 0.2 * n;
                        double out = f == 1 ? side : 1.0;
                        double complex R = 0.1 * out * cos(n * (thk - thf)) / (2 * I * cimag(lam));
                        h += R / (I * w - lam) + conj(R) / (I * w - conj(lam));
                    }
                seed ^= seed << 13, seed ^= seed >> 7, seed ^= seed << 17;
                double u = (double)(seed >> 11) / 9007199254740992.0 - 0.5;
                s->h[l + i * nl] = -w * w * h * (1 + 0.003 * u);
            }
        }
    ema_modal_config cfg = ema_modal_config_default();
    cfg.band_hz[0] = 20;
    cfg.band_hz[1] = 400;
    ema_mode_set *ms = NULL;
    ema_error err;
    double t0 = now_s();
    if (ema_wavenumber_modes(s, &cfg, NULL, NULL, &ms, NULL, NULL, &err)) {
        fprintf(stderr, "bench_lsce: wavenumber: %s\n", err.detail);
        return 1;
    }
    double t1 = now_s();
    printf("pLSCF per wavenumber, ring of %zu points x %zu responses x %zu lines, orders %d..%d "
           "in each of %zu harmonics: %.3f s; %zu modes (model: 24 in the band, the 12 of odd n "
           "seen by the response at 90 degrees in a sin harmonic too: 36)\n",
           N, nfix, nl, cfg.order_min, cfg.order_max, N, t1 - t0, ms->n_modes);
    ema_mode_set_free(ms);
    ema_frf_set_free(s);
    return 0;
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
    return bench_wavenumber();
}
