/* LSCE benchmark. First a virtual rim-fixed hammer test from the independent generator
 * (ringgen frf --no-rim: 34 points x tread and sidewall = 68 FRFs x 601 lines, 20-320 Hz, no
 * noise), `ema modes --method lsce` at its defaults (orders 2..60) stage by stage: reading the
 * UFF file, the band's impulse responses, the virtual responses, the QR, the poles per order,
 * the mode vectors, the stabilization classes, the selection, LSFD; best and median of 7 runs,
 * and the accuracy (distinct lines of the truth found within 0.1 %); then the identification
 * chain of `ema modes --method lsce` on that file (ema_identify, with the merging of modes found
 * twice and the uncertainty per mode) by its own stage times. Then 102 FRFs x 2000 lines
 * (102 responses, one reference, 12 modes), model orders 2..100, then automatic selection and
 * LSFD; the same for pLSCF (orders 2..60, the scalar common denominator: m = 1), and pLSCF per
 * circumferential wavenumber on a ring of 34 points. */
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>
#include "ema.h"
#include "modal_private.h"
#include "../tests/ring_truth.h"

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

/* CPU seconds of the process (every thread), for a figure less sensitive to the machine's
 * load than the wall clock. */
static double cpu_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int cmp_dbl(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

#define RUNS 7
enum { T_READ, T_IR, T_VIRT, T_QR, T_POLES, T_VEC, T_CLASS, T_SEL, T_LSFD, T_LSCE, T_ALL, T_CPU, T_N };

/* The ring test of the independent generator, stage by stage. Skipped without EMA_RINGGEN. */
static int bench_ring(void)
{
    char dir[256], args[512], path[600];
    const char *tmp = getenv("TMPDIR");
    snprintf(dir, sizeof dir, "%s/ema-bench-XXXXXX", tmp ? tmp : "/tmp");
    if (!mkdtemp(dir))
        return 1;
    snprintf(args, sizeof args, "frf -o '%s' --seed 1 --snr-db inf --no-rim", dir);
    if (ring_generate(args)) {
        printf("LSCE on the ringgen test: skipped (EMA_RINGGEN not set or failed)\n");
        rmdir(dir);
        return 0;
    }
    ring_truth truth;
    snprintf(path, sizeof path, "%s/frf.uff", dir);
    ema_error err;
    double t[T_N][RUNS];
    ema_mode_set *ms = NULL;
    size_t n_orders = 0, n_aberth = 0, n_frf = 0, n_lines = 0;
    int rc = 1;
    if (ring_truth_read(dir, &truth))
        goto out;
    for (int r = 0; r < RUNS; r++) {
        double t0 = now_s();
        ema_frf_set *s = NULL;
        if (ema_uff_read_frf_set(path, &s, &err)) {
            fprintf(stderr, "bench_lsce: %s\n", err.detail);
            goto out;
        }
        double t1 = now_s(), c1 = cpu_s();
        ema_stab_diagram *d = NULL;
        ema_lsce_timing tm;
        if (ema_lsce_poles_timed(s, NULL, &d, &tm, &err)) {
            fprintf(stderr, "bench_lsce: %s\n", err.detail);
            ema_frf_set_free(s);
            goto out;
        }
        double t2 = now_s();
        double complex *lam = NULL;
        size_t n = 0;
        ema_lsfd_result *fit = NULL;
        if (ema_stab_select(d, NULL, &lam, &n, &err)) {
            fprintf(stderr, "bench_lsce: %s\n", err.detail);
            goto out;
        }
        double t3 = now_s();
        ema_mode_set_free(ms);
        ms = NULL;
        if (ema_lsfd_fit(s, NULL, lam, n, 1, &fit, &err) ||
            ema_modal_modes(s, fit, "lsce", &ms, &err)) {
            fprintf(stderr, "bench_lsce: %s\n", err.detail);
            goto out;
        }
        double t4 = now_s();
        t[T_CPU][r] = cpu_s() - c1;
        t[T_READ][r] = t1 - t0, t[T_IR][r] = tm.ir_s, t[T_VIRT][r] = tm.virtual_s;
        t[T_QR][r] = tm.qr_s, t[T_POLES][r] = tm.poles_s, t[T_VEC][r] = tm.vectors_s;
        t[T_CLASS][r] = tm.classify_s, t[T_SEL][r] = t3 - t2, t[T_LSFD][r] = t4 - t3;
        t[T_LSCE][r] = t4 - t1, t[T_ALL][r] = t4 - t0;
        n_orders = tm.n_orders, n_aberth = tm.n_aberth, n_frf = s->n_frf, n_lines = s->n_freq;
        free(lam);
        ema_lsfd_result_free(fit);
        ema_stab_diagram_free(d);
        ema_frf_set_free(s);
    }
    static const char *const names[T_N] = {
        "reading the UFF file", "the band's impulse responses", "virtual responses (SVD)",
        "least-squares matrix and QR", "poles of every order", "mode vectors of every order",
        "stabilization classes", "selection", "LSFD and mode set",
        "poles to modes (all but reading)", "total", "poles to modes, CPU time"};
    printf("LSCE on the ringgen test (%zu FRFs x %zu lines, orders 2..60: %zu computed, %zu of "
           "them with Ehrlich-Aberth roots), best / median of %d runs:\n",
           n_frf, n_lines, n_orders, n_aberth, RUNS);
    for (int k = 0; k < T_N; k++) {
        qsort(t[k], RUNS, sizeof t[k][0], cmp_dbl);
        printf("  %-34s %8.4f s  %8.4f s\n", names[k], t[k][0], t[k][RUNS / 2]);
    }
    size_t nl = 0, found = ring_distinct_found(&truth, ms, 20, 320, 0.001, 0.001, &nl);
    printf("  %zu modes; %zu of the %zu truth lines more than 0.1 %% from every other found "
           "within 0.1 %%; poles to modes %.0fx (wall) and %.0fx (CPU) faster than the 14.2 s "
           "measured for sdypy-EMA's LSCE on the same data and machine\n",
           ms->n_modes, found, nl, 14.2 / t[T_LSCE][0], 14.2 / t[T_CPU][0]);
    /* The identification chain of ema modes --method lsce on the same file (ema_identify: the
     * screening, the merging of modes found twice and the uncertainty per mode besides), with
     * its own stage times. */
    {
        ema_identify_timing it[RUNS];
        size_t n_modes = 0;
        for (int r = 0; r < RUNS; r++) {
            ema_frf_set *s = NULL;
            if (ema_uff_read_frf_set(path, &s, &err)) {
                fprintf(stderr, "bench_lsce: %s\n", err.detail);
                goto out;
            }
            ema_identify_config ic = ema_identify_config_default();
            ic.method = 1;
            ema_identify_result res;
            if (ema_identify(s, &ic, &res, &err)) {
                fprintf(stderr, "bench_lsce: identify: %s\n", err.detail);
                ema_frf_set_free(s);
                goto out;
            }
            it[r] = res.timing;
            n_modes = res.modes->n_modes;
            ema_identify_result_free(&res);
            ema_frf_set_free(s);
        }
        static const char *const inames[] = {
            "screening and route", "impulse responses (IFFT, SVD)", "least-squares matrix and QR",
            "poles of every order", "mode vectors of every order", "classes and selection",
            "LSFD, uncertainty, mode set", "the whole chain", "the whole chain, CPU time"};
        printf("  ema_identify (ema modes --method lsce without reading and writing), best / median "
               "of %d runs; %zu modes after merging those found twice:\n", RUNS, n_modes);
        for (int k = 0; k < 9; k++) {
            double v[RUNS];
            for (int r = 0; r < RUNS; r++) {
                const ema_identify_timing *q = &it[r];
                const ema_stage_time *st[] = {&q->screening, &q->impulse, &q->least_squares,
                                              &q->poles, &q->mode_vectors, &q->stabilization,
                                              &q->lsfd, &q->total, &q->total};
                v[r] = k == 8 ? st[k]->cpu_s : st[k]->wall_s;
            }
            qsort(v, RUNS, sizeof v[0], cmp_dbl);
            printf("    %-34s %8.4f s  %8.4f s\n", inames[k], v[0], v[RUNS / 2]);
        }
    }
    rc = 0;
out:
    ema_mode_set_free(ms);
    static const char *const files[] = {"frf.uff", "truth.csv", "truth.json", "params.json",
                                        "campaign.json"};
    for (size_t k = 0; k < sizeof files / sizeof files[0]; k++) {
        snprintf(path, sizeof path, "%s/%s", dir, files[k]);
        remove(path);
    }
    rmdir(dir);
    return rc;
}

int main(void)
{
    if (bench_ring())
        return 1;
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
