/* The tire model against independent truths: limiting cases with their own closed forms, the
 * O(1/N^2) convergence of the finite differences, the DFT path against the dense eigenproblem,
 * mass normalisation and orthogonality, FRFs by modal superposition against a direct solve,
 * reciprocity, the measured GL073A table, and every bad input. */
#include <complex.h>
#include <string.h>
#include <unistd.h>

#include "ema_test.h"
#include "ema.h"

static char tmpdir[256];

static int setup(void **state)
{
    (void)state;
    return ema_test_tmpdir(tmpdir, sizeof tmpdir) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    rmdir(tmpdir);
    return 0;
}

/* Parameters with "high-entropy" values, not the defaults. */
static void odd_params(ema_tire_params *p)
{
    ema_tire_params_default(p);
    p->belt_radius_m = 0.6173;
    p->tread_mass_kg_per_m = 17.31;
    p->bending_stiffness_n_m2 = 211.7;
    p->tension_n = 139512.0;
    p->k1_n_per_m2 = 4.317e6;
    p->sidewall_mass_kg_per_m = 6.529;
    p->k2_n_per_m2 = 3.185e6;
}

/* The 2x2 roots satisfy det(K - lambda M) = 0, and the ratio V/W of the second row equals the
 * one of the first row, (k11 - lambda m_t) / k1. */
static void test_continuous_roots(void **state)
{
    (void)state;
    ema_tire_params p;
    odd_params(&p);
    for (int n = 0; n <= 12; n++) {
        double f[2], r[2];
        assert_int_equal(ema_tire_continuous(&p, n, f, r, NULL), EMA_OK);
        double kap2 = (n / p.belt_radius_m) * (n / p.belt_radius_m);
        double k11 = p.bending_stiffness_n_m2 * kap2 * kap2 + p.tension_n * kap2 + p.k1_n_per_m2;
        double k22 = p.k1_n_per_m2 + p.k2_n_per_m2;
        for (int i = 0; i < 2; i++) {
            double l = pow(2 * M_PI * f[i], 2);
            double det = (k11 - l * p.tread_mass_kg_per_m) * (k22 - l * p.sidewall_mass_kg_per_m) -
                         p.k1_n_per_m2 * p.k1_n_per_m2;
            assert_close(det / (k11 * k22), 0.0, 0, 1e-10);
            assert_close(r[i], (k11 - l * p.tread_mass_kg_per_m) / p.k1_n_per_m2, 1e-8, 1e-12);
        }
        assert_true(f[0] < f[1]);
        assert_true(r[0] > 0);   /* same-direction */
        assert_true(r[1] < 0);   /* opposite-direction */
    }
}

/* Limits with their own closed forms: k1 -> infinity locks sidewall to tread, a beam of mass
 * m_t + m_s on a foundation k2; m_s -> 0 leaves a tread-only beam on the series foundation
 * k1 k2 / (k1 + k2): omega^2 = (EI k^4 + T k^2 + k_f) / m. */
static void test_limits(void **state)
{
    (void)state;
    ema_tire_params p;
    odd_params(&p);
    ema_tire_params q = p;
    q.k1_n_per_m2 = 1e15;
    ema_tire_params s = p;
    s.sidewall_mass_kg_per_m = 1e-9;
    for (int n = 0; n <= 10; n++) {
        double k = n / p.belt_radius_m, f[2];
        double el = p.bending_stiffness_n_m2 * pow(k, 4) + p.tension_n * k * k;
        assert_int_equal(ema_tire_continuous(&q, n, f, NULL, NULL), EMA_OK);
        double want = sqrt((el + p.k2_n_per_m2) /
                           (p.tread_mass_kg_per_m + p.sidewall_mass_kg_per_m)) / (2 * M_PI);
        assert_close(f[0], want, 1e-7, 0);
        assert_int_equal(ema_tire_continuous(&s, n, f, NULL, NULL), EMA_OK);
        double kf = p.k1_n_per_m2 * p.k2_n_per_m2 / (p.k1_n_per_m2 + p.k2_n_per_m2);
        want = sqrt((el + kf) / p.tread_mass_kg_per_m) / (2 * M_PI);
        assert_close(f[0], want, 1e-7, 0);
    }
}

/* The FD frequencies approach the continuous ones, with error ratio err(N)/err(2N) near 4
 * (checked from N = 100 on, where the (n/N)^4 term of the stencil error is below 2 %). */
static void test_fd_convergence(void **state)
{
    (void)state;
    ema_tire_params p;
    odd_params(&p);
    for (int n = 1; n <= 8; n++) {
        double fc[2];
        assert_int_equal(ema_tire_continuous(&p, n, fc, NULL, NULL), EMA_OK);
        double prev[2] = {0, 0};
        for (int N = 50; N <= 800; N *= 2) {
            double f[2];
            assert_int_equal(ema_tire_fd_harmonic(&p, N, n, f, NULL, NULL), EMA_OK);
            for (int i = 0; i < 2; i++) {
                double e = fabs(f[i] - fc[i]);
                assert_true(f[i] <= fc[i]);  /* the stencil symbols under-estimate k^2 */
                if (N > 100 && prev[i] > 1e-9 * fc[i]) {
                    double rate = prev[i] / e;
                    if (!(rate > 3.8 && rate < 4.2))
                        fail_msg("n = %d family %d N = %d: error ratio %g, expected ~4", n, i, N,
                                 rate);
                }
                prev[i] = e;
            }
        }
        assert_true(prev[0] < 1e-3 * fc[0]);  /* N = 800 */
    }
}

/* Frequencies, families and shapes of the DFT path equal those of the dense eigenproblem. */
static void test_dft_equals_dense(void **state)
{
    (void)state;
    ema_tire_params p;
    odd_params(&p);
    int Ns[] = {7, 24, 61};
    for (size_t t = 0; t < 3; t++) {
        int N = Ns[t];
        ema_mode_set *a, *b;
        ema_error err;
        assert_int_equal(ema_tire_modes(&p, N, EMA_TIRE_SOLVER_DFT, -1, &a, &err), EMA_OK);
        assert_int_equal(ema_tire_modes(&p, N, EMA_TIRE_SOLVER_DENSE, -1, &b, &err), EMA_OK);
        assert_int_equal(a->n_modes, 2 * (size_t)N);
        assert_int_equal(b->n_modes, 2 * (size_t)N);
        for (size_t j = 0; j < a->n_modes; j++) {
            const ema_mode *x = &a->modes[j], *y = &b->modes[j];
            assert_close(y->frequency_hz, x->frequency_hz, 1e-9, 0);
            assert_int_equal(y->n, x->n);
            assert_string_equal(y->family, x->family);
            assert_close(y->damping_ratio, x->damping_ratio, 1e-9, 0);
            for (size_t i = 0; i < a->n_dof; i++)
                assert_close(creal(y->shape[i]), creal(x->shape[i]), 0, 1e-7);
        }
        ema_mode_set_free(a);
        ema_mode_set_free(b);
    }
}

/* phi^T M phi = I and phi^T K phi = diag(omega^2) on a non-uniform model (sensor masses, a stiff
 * splice), where no circulant shortcut exists. */
static void test_mass_normalisation(void **state)
{
    (void)state;
    ema_tire_params p;
    odd_params(&p);
    int N = 30;
    ema_tire_fd *fd;
    assert_int_equal(ema_tire_fd_alloc(&p, N, &fd, NULL), EMA_OK);
    fd->tread_mass_kg[0] += 0.057;
    fd->sidewall_mass_kg[7] += 0.031;
    fd->bending_stiffness_n_m2[12] *= 3.3;
    fd->tension_n[19] *= 1.21;
    ema_mode_set *ms;
    assert_int_equal(ema_tire_fd_modes(fd, -1, &ms, NULL), EMA_OK);
    assert_int_equal(ms->n_modes, 2 * (size_t)N);
    size_t n2 = 2 * (size_t)N;
    double *K = calloc(n2 * n2, sizeof *K), *m = calloc(n2, sizeof *m);
    assert_int_equal(ema_tire_fd_assemble(fd, K, n2, m, NULL), EMA_OK);
    for (size_t a = 0; a < n2; a++) {
        double wa = pow(2 * M_PI * ms->modes[a].frequency_hz, 2);
        if (a > 0)
            assert_true(ms->modes[a].frequency_hz >= ms->modes[a - 1].frequency_hz);
        for (size_t b = 0; b < n2; b++) {
            double mm = 0, kk = 0;
            for (size_t i = 0; i < n2; i++) {
                double pa = creal(ms->modes[a].shape[i]);
                mm += pa * m[i] * creal(ms->modes[b].shape[i]);
                double ki = 0;
                for (size_t j = 0; j < n2; j++)
                    ki += K[i + j * n2] * creal(ms->modes[b].shape[j]);
                kk += pa * ki;
            }
            assert_close(mm, a == b ? 1.0 : 0.0, 0, 1e-10);
            assert_close(kk, a == b ? wa : 0.0, 0, 1e-9 * wa + 1e-6);
        }
    }
    free(K);
    free(m);
    ema_mode_set_free(ms);
    ema_tire_fd_free(fd);
}

/* Family names follow the sign of the sidewall/tread product of each shape; the points table
 * places tread node 1 + i and sidewall node 1001 + i at 360 i / N degrees. */
static void test_families_and_nodes(void **state)
{
    (void)state;
    ema_tire_params p;
    ema_tire_params_default(&p);
    int N = 40;
    for (int solver = 0; solver < 3; solver++) {
        ema_mode_set *ms;
        assert_int_equal(ema_tire_modes(&p, N, (ema_tire_solver)solver, 10, &ms, NULL), EMA_OK);
        assert_int_equal(ms->n_modes, 2 + 4 * 10);
        for (size_t j = 0; j < ms->n_modes; j++) {
            double dot = 0;
            for (int i = 0; i < N; i++)
                dot += creal(ms->modes[j].shape[i]) * creal(ms->modes[j].shape[N + i]);
            assert_string_equal(ms->modes[j].family, dot > 0 ? "same-direction"
                                                            : "opposite-direction");
            assert_true(ms->modes[j].n >= 0 && ms->modes[j].n <= 10);
        }
        assert_int_equal(ms->dof_node[0], 1);
        assert_int_equal(ms->dof_node[N], 1001);
        const ema_point *pt = ema_mode_set_point(ms, 1001 + 10);
        assert_non_null(pt);
        assert_string_equal(pt->part, "sidewall");
        assert_close(pt->angle_deg, 90.0, 0, 1e-12);
        /* a doublet: cos member then sin member, each with a positive projection */
        for (size_t j = 0; j + 1 < ms->n_modes; j++)
            if (ms->modes[j].n == 3 && ms->modes[j + 1].n == 3 &&
                strcmp(ms->modes[j].family, ms->modes[j + 1].family) == 0) {
                double c = 0, s = 0;
                for (int i = 0; i < N; i++) {
                    c += creal(ms->modes[j].shape[i]) * cos(2 * M_PI * 3 * i / N);
                    s += creal(ms->modes[j + 1].shape[i]) * sin(2 * M_PI * 3 * i / N);
                }
                assert_true(c > 0 && s > 0);
                assert_close(creal(ms->modes[j + 1].shape[0]), 0.0, 0, 1e-9);
                break;
            }
        ema_mode_set_free(ms);
    }
}

/* Where the defaults come from (docs/tire-model.md, "Default parameters"): the tension is
 * p b_belt R with b_belt = 0.330 m, the tread mass 79.8 kg over 2 pi R, and the other five are the
 * least-squares fit of the closed form's ratios to the 18 measured modes with m_t the scale. The
 * last claim is checked by fitting again with another code path (the identification of
 * ema/tire_fit.h, started far from the defaults): it must land on the defaults to their four
 * digits. */
static void test_defaults_provenance(void **state)
{
    (void)state;
    ema_tire_params d;
    ema_tire_params_default(&d);
    assert_close(d.tension_n, d.pressure_pa * 0.330 * d.belt_radius_m, 0, 0.5);
    assert_close(d.tread_mass_kg_per_m, 79.8 / (2.0 * M_PI * d.belt_radius_m), 2e-3, 0);
    char path[512];
    ema_tire_measured *m;
    assert_int_equal(ema_tire_measured_read(ema_test_data(path, sizeof path,
                                                          "tire/gl073a-measured-modes.csv"),
                                            &m, NULL),
                     EMA_OK);
    ema_tire_params start = d;
    start.bending_stiffness_n_m2 *= 2.3;
    start.tension_n *= 0.7;
    start.k1_n_per_m2 *= 1.5;
    start.k2_n_per_m2 *= 0.6;
    start.sidewall_mass_kg_per_m *= 1.4;
    ema_tire_fit_config cfg = ema_tire_fit_config_default();
    cfg.use_n_min = 0;
    cfg.use_n_max = EMA_TIRE_MAX_N;
    cfg.free_mask = EMA_TIRE_FIT_STIFFNESSES | (1u << EMA_TIRE_FIT_MS);
    ema_tire_fit_result *r;
    assert_int_equal(ema_tire_fit_identify(m, &start, &cfg, &r, NULL), EMA_OK);
    assert_int_equal(r->n_used, 18);
    /* the defaults are rounded to four digits (T is the scale: its digits are p b R's) */
    assert_close(r->params.bending_stiffness_n_m2, d.bending_stiffness_n_m2, 1e-3, 0);
    assert_close(r->params.tension_n, d.tension_n, 1e-3, 0);
    assert_close(r->params.k1_n_per_m2, d.k1_n_per_m2, 1e-3, 0);
    assert_close(r->params.k2_n_per_m2, d.k2_n_per_m2, 1e-3, 0);
    assert_close(r->params.sidewall_mass_kg_per_m, d.sidewall_mass_kg_per_m, 1e-3, 0);
    ema_tire_fit_result_free(r);
    ema_tire_measured_free(m);
}

/* Above 1000 segments the sidewall and rim nodes move to the next power of ten, so that no node
 * number is shared; the per-harmonic paths take any N, the dense path 1000. */
static void test_large_n(void **state)
{
    (void)state;
    assert_int_equal(ema_tire_sidewall_node0(1000), 1001);
    assert_int_equal(ema_tire_rim_node(1000), 2001);
    assert_int_equal(ema_tire_sidewall_node0(1001), 10001);
    assert_int_equal(ema_tire_sidewall_node0(9999), 10001);
    assert_int_equal(ema_tire_sidewall_node0(10000), 100001);
    assert_int_equal(ema_tire_rim_node(2176), 20001);
    ema_tire_params p;
    odd_params(&p);
    const int Ns[2] = {2176, 20000};
    for (int t = 0; t < 2; t++) {
        int N = Ns[t];
        ema_mode_set *ms;
        ema_error err;
        assert_int_equal(ema_tire_modes(&p, N, EMA_TIRE_SOLVER_DFT, 3, &ms, &err), EMA_OK);
        assert_int_equal(ms->n_modes, 14);
        assert_int_equal(ms->n_dof, 2 * (size_t)N);
        assert_int_equal(ms->dof_node[N - 1], N);
        assert_int_equal(ms->dof_node[N], ema_tire_sidewall_node0(N));
        for (size_t j = 0; j < ms->n_modes; j++) {
            const ema_mode *md = &ms->modes[j];
            double f[2];
            assert_int_equal(ema_tire_fd_harmonic(&p, N, md->n, f, NULL, NULL), EMA_OK);
            assert_close(md->frequency_hz,
                         f[strcmp(md->family, "same-direction") == 0 ? 0 : 1], 1e-12, 0);
        }
        ema_mode_set_free(ms);
    }
    ema_mode_set *ms = NULL;
    ema_error err;
    assert_int_equal(ema_tire_modes(&p, 1001, EMA_TIRE_SOLVER_DENSE, 3, &ms, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "dense"));
    assert_int_equal(ema_tire_max_segments(EMA_TIRE_SOLVER_DFT), EMA_TIRE_MAX_SEGMENTS_DFT);
    /* a mode set whose shapes would not fit in memory is refused, with the way out named */
    assert_int_equal(ema_tire_modes(&p, 1000000, EMA_TIRE_SOLVER_DFT, -1, &ms, &err),
                     EMA_EINVAL);
    assert_non_null(strstr(err.detail, "fewer wavenumbers"));
}

/* Single-mode damping values: Rayleigh zeta = alpha/(2w) + beta w/2, and the modal table. */
static void test_damping(void **state)
{
    (void)state;
    ema_tire_params p;
    odd_params(&p);
    p.alpha_per_s = 7.31;
    p.beta_s = 4.1e-5;
    double w = 2 * M_PI * 123.4;
    assert_close(ema_tire_damping_ratio(&p, 0, 3, 123.4), 7.31 / (2 * w) + 4.1e-5 * w / 2, 1e-12,
                 0);
    p.damping = EMA_TIRE_DAMPING_STIFFNESS;
    assert_close(ema_tire_damping_ratio(&p, 1, 3, 123.4), 4.1e-5 * w / 2, 1e-12, 0);
    p.damping = EMA_TIRE_DAMPING_MODAL;
    p.zeta0 = 0.0237;
    p.zeta_opposite[3] = 0.0189;
    assert_close(ema_tire_damping_ratio(&p, 1, 3, 123.4), 0.0189, 0, 0);
    assert_close(ema_tire_damping_ratio(&p, 0, 3, 123.4), 0.0237, 0, 0);
    assert_close(ema_tire_damping_ratio(&p, 1, 99, 123.4), 0.0237, 0, 0);
}

/* The sensor mass's per-harmonic frequencies (the secular equation over the uniform tire's
 * harmonics) against the dense FD eigenproblem (LAPACK on the assembled 2N x 2N matrices, the
 * point mass in the mass matrix): every cos and sin member of n <= 64 is a dense frequency, to
 * 1e-9 below 400 Hz and 1e-7 up to the 6 kHz of opposite-direction n = 64. N = 240 takes every
 * harmonic's poles; N = 600 also the far harmonics' static terms (n = 257..300). The continuous
 * model's against the FD model's extrapolated to N -> infinity (Richardson, O(1/N^2), N = 20000
 * and 40000), to 1e-10. */
static void test_sensor_mass_exact(void **state)
{
    (void)state;
    ema_tire_params p;
    odd_params(&p);
    p.effect = EMA_TIRE_EFFECT_SENSOR_MASS;
    p.sensor_mass_kg = 0.63;
    int Ns[] = {240, 600};
    for (size_t t = 0; t < 2; t++) {
        int N = Ns[t];
        ema_mode_set *ms;
        assert_int_equal(ema_tire_effect_modes(&p, N, EMA_TIRE_SOLVER_DENSE, -1, &ms, NULL),
                         EMA_OK);
        assert_int_equal(ms->n_modes, 2 * (size_t)N);
        double worst = 0.0, worst_band = 0.0, max_shift = 0.0;
        for (int n = 0; n <= 64; n++) {
            double fc[2], fs[2];
            assert_int_equal(ema_tire_effect_harmonic(&p, N, n, fc, fs, NULL), EMA_OK);
            for (int k = 0; k < 4; k++) {
                double f = k < 2 ? fc[k] : fs[k - 2], e = INFINITY;
                for (size_t j = 0; j < ms->n_modes; j++)
                    e = fmin(e, fabs(ms->modes[j].frequency_hz / f - 1.0));
                worst = fmax(worst, e);
                if (f < 400.0)
                    worst_band = fmax(worst_band, e);
            }
            max_shift = fmax(max_shift, 1.0 - fc[0] / fs[0]);
        }
        print_message("# sensor mass, N = %d: against the dense model %.2e below 400 Hz, %.2e "
                      "in all (largest split %.3f %%)\n", N, worst_band, worst,
                      100.0 * max_shift);
        assert_true(worst_band <= 1e-9);
        assert_true(worst <= 1e-7);
        assert_true(max_shift > 3e-3); /* the effect is there to be missed */
        ema_mode_set_free(ms);
    }
    double worst = 0.0;
    for (int n = 0; n <= 20; n++) {
        double c[2], s[2], a[2], b[2], x[2], y[2];
        assert_int_equal(ema_tire_effect_harmonic(&p, 0, n, c, s, NULL), EMA_OK);
        assert_int_equal(ema_tire_effect_harmonic(&p, 20000, n, a, b, NULL), EMA_OK);
        assert_int_equal(ema_tire_effect_harmonic(&p, 40000, n, x, y, NULL), EMA_OK);
        for (int f = 0; f < 2; f++)
            worst = fmax(worst, fabs((4.0 * x[f] - a[f]) / 3.0 / c[f] - 1.0));
    }
    print_message("# sensor mass, continuous: worst %.2e against FD extrapolated\n", worst);
    assert_true(worst <= 1e-10);
}

static void compare_frf(const ema_frf_set *a, const ema_frf_set *b, double rtol)
{
    assert_int_equal(a->n_frf, b->n_frf);
    assert_int_equal(a->n_freq, b->n_freq);
    for (size_t q = 0; q < a->n_frf; q++) {
        double peak = 0;
        for (size_t k = 0; k < a->n_freq; k++)
            peak = fmax(peak, cabs(a->h[k + q * a->n_freq]));
        for (size_t k = 0; k < a->n_freq; k++) {
            double complex d = a->h[k + q * a->n_freq] - b->h[k + q * a->n_freq];
            if (!(cabs(d) <= rtol * peak))
                fail_msg("FRF %zu line %zu: %g%+gi vs %g%+gi", q, k,
                         creal(a->h[k + q * a->n_freq]), cimag(a->h[k + q * a->n_freq]),
                         creal(b->h[k + q * a->n_freq]), cimag(b->h[k + q * a->n_freq]));
        }
    }
}

/* Modal superposition equals the direct dynamic-stiffness solve, for Rayleigh and for modal
 * damping, on a uniform (DFT modes) and a non-uniform (dense modes) model; H_ab = H_ba. */
static void test_frf_modal_equals_direct(void **state)
{
    (void)state;
    ema_tire_params p;
    odd_params(&p);
    p.alpha_per_s = 9.7;
    p.beta_s = 2.9e-5;
    double ex[3] = {0.0, 90.0, 180.0}, rs[4] = {0.0, 90.0, 45.0, 270.0};
    int side[4] = {0, 0, 1, 1};
    ema_tire_frf_config c;
    ema_tire_frf_config_default(&c);
    c.n_excite = 3;
    c.excite_deg = ex;
    c.n_resp = 4;
    c.resp_deg = rs;
    c.resp_sidewall = side;
    c.f0_hz = 0.0;
    c.df_hz = 2.5;
    c.n_freq = 121;
    for (int variant = 0; variant < 4; variant++) {
        ema_tire_params q = p;
        if (variant & 1) {
            q.damping = EMA_TIRE_DAMPING_MODAL;
            q.zeta0 = 0.021;
            q.zeta_same[1] = 0.0192;
            q.zeta_opposite[2] = 0.0215;
        }
        ema_tire_fd *fd;
        assert_int_equal(ema_tire_fd_alloc(&q, 16, &fd, NULL), EMA_OK);
        if (variant & 2)
            fd->tread_mass_kg[5] += 0.043;
        ema_frf_set *a, *b;
        ema_error err;
        c.method = EMA_TIRE_FRF_MODAL;
        c.type = variant == 3 ? EMA_FRF_MOBILITY : EMA_FRF_ACCELERANCE;
        assert_int_equal(ema_tire_frf(fd, &c, &a, &err), EMA_OK);
        c.method = EMA_TIRE_FRF_DIRECT;
        assert_int_equal(ema_tire_frf(fd, &c, &b, &err), EMA_OK);
        compare_frf(a, b, 1e-9);
        /* reciprocity: excitation 0 deg / response 90 deg (FRF 1) against 90 / 0 (FRF 4) */
        for (size_t k = 0; k < a->n_freq; k++)
            assert_close(cabs(a->h[k + 1 * a->n_freq] - a->h[k + 4 * a->n_freq]), 0.0, 0,
                         1e-10 * (cabs(a->h[k + a->n_freq]) + 1e-12));
        assert_int_equal(a->ref_node[5], 1 + 4);
        assert_int_equal(a->resp_node[2], 1001 + 2);
        assert_null(a->coherence);
        ema_frf_set_free(a);
        ema_frf_set_free(b);
        ema_tire_fd_free(fd);
    }
}

/* A point force at 0 degrees, response at 0: at a line far below the first resonance the
 * receptance is the static flexibility sum over harmonics of the FD model, computed here from
 * the 2x2 symbols: x = sum_n c_n [K_n^-1]_ww / N with K_n the per-segment harmonic stiffness. */
static void test_frf_static_limit(void **state)
{
    (void)state;
    ema_tire_params p;
    odd_params(&p);
    p.alpha_per_s = 0;
    p.beta_s = 0;
    int N = 20;
    ema_tire_fd *fd;
    assert_int_equal(ema_tire_fd_alloc(&p, N, &fd, NULL), EMA_OK);
    double ex = 0, rs = 0;
    ema_tire_frf_config c;
    ema_tire_frf_config_default(&c);
    c.n_excite = 1;
    c.excite_deg = &ex;
    c.n_resp = 1;
    c.resp_deg = &rs;
    c.f0_hz = 0;
    c.df_hz = 1;
    c.n_freq = 1;
    c.type = EMA_FRF_RECEPTANCE;
    ema_frf_set *a;
    assert_int_equal(ema_tire_frf(fd, &c, &a, NULL), EMA_OK);
    double ds = fd->segment_length_m, want = 0;
    for (int n = 0; n < N; n++) {
        double s = 2 * sin(M_PI * n / N) / ds, s2 = s * s;
        double k11 = ds * (p.bending_stiffness_n_m2 * s2 * s2 + p.tension_n * s2 + p.k1_n_per_m2);
        double k12 = -ds * p.k1_n_per_m2, k22 = ds * (p.k1_n_per_m2 + p.k2_n_per_m2);
        want += k22 / (k11 * k22 - k12 * k12) / N;
    }
    assert_close(creal(a->h[0]), want, 1e-10, 0);
    assert_close(cimag(a->h[0]), 0.0, 0, 1e-20);
    ema_frf_set_free(a);
    ema_tire_fd_free(fd);
}

static void expect_einval(const ema_tire_params *p, const char *name)
{
    ema_error err;
    assert_int_equal(ema_tire_params_check(p, &err), EMA_EINVAL);
    if (!strstr(err.detail, name))
        fail_msg("detail \"%s\" does not name %s", err.detail, name);
    double f[2];
    assert_int_equal(ema_tire_continuous(p, 1, f, NULL, &err), EMA_EINVAL);
    ema_mode_set *ms;
    assert_int_equal(ema_tire_modes(p, 12, EMA_TIRE_SOLVER_DENSE, -1, &ms, &err), EMA_EINVAL);
    assert_null(ms);
}

static void test_bad_input(void **state)
{
    (void)state;
    ema_tire_params p, q;
    ema_tire_params_default(&p);
    assert_int_equal(ema_tire_params_check(&p, NULL), EMA_OK);
    q = p; q.tread_mass_kg_per_m = -1; expect_einval(&q, "tread_mass_kg_per_m");
    q = p; q.tread_mass_kg_per_m = 0; expect_einval(&q, "tread_mass_kg_per_m");
    q = p; q.sidewall_mass_kg_per_m = 0; expect_einval(&q, "sidewall_mass_kg_per_m");
    q = p; q.k1_n_per_m2 = 0; expect_einval(&q, "k1_n_per_m2");
    q = p; q.k2_n_per_m2 = -5; expect_einval(&q, "k2_n_per_m2");
    q = p; q.bending_stiffness_n_m2 = -0.1; expect_einval(&q, "bending_stiffness_n_m2");
    q = p; q.tension_n = NAN; expect_einval(&q, "tension_n");
    q = p; q.belt_radius_m = 0.9; expect_einval(&q, "belt_radius_m");
    q = p; q.zeta0 = 1.5; expect_einval(&q, "zeta0");
    q = p; q.zeta_same[4] = 1.0; expect_einval(&q, "zeta_same[4]");
    q = p; q.damping = (ema_tire_damping)7; expect_einval(&q, "damping");
    ema_error err;
    ema_mode_set *ms;
    assert_int_equal(ema_tire_modes(&p, 2, EMA_TIRE_SOLVER_DFT, -1, &ms, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "n_segments"));
    assert_int_equal(ema_tire_modes(&p, 12, EMA_TIRE_SOLVER_DFT, 8, &ms, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "max_wavenumber"));
    assert_int_equal(ema_tire_modes(&p, 1001, EMA_TIRE_SOLVER_DENSE, 3, &ms, &err), EMA_EINVAL);
    assert_int_equal(ema_tire_modes(&p, EMA_TIRE_MAX_SEGMENTS_DFT + 1, EMA_TIRE_SOLVER_DFT, 3,
                                    &ms, &err),
                     EMA_EINVAL);
    q = p; q.has_model = 1; q.model_solver = EMA_TIRE_SOLVER_DENSE; q.model_segments = 1001;
    expect_einval(&q, "model");
    double f[2];
    assert_int_equal(ema_tire_continuous(&p, -1, f, NULL, &err), EMA_EINVAL);
    assert_int_equal(ema_tire_fd_harmonic(&p, 10, 6, f, NULL, &err), EMA_EINVAL);
    ema_tire_fd *fd;
    assert_int_equal(ema_tire_fd_alloc(&p, 2, &fd, &err), EMA_EINVAL);
    assert_null(fd);
    assert_int_equal(ema_tire_fd_alloc(&p, 10, &fd, NULL), EMA_OK);
    fd->k1_n_per_m[3] = 0;
    assert_int_equal(ema_tire_fd_modes(fd, -1, &ms, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "k1_n_per_m[3]"));
    fd->k1_n_per_m[3] = 1e5;
    fd->sidewall_mass_kg[9] = -0.1;
    assert_int_equal(ema_tire_fd_check(fd, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "sidewall_mass_kg[9]"));
    fd->sidewall_mass_kg[9] = 0.1;
    ema_tire_frf_config c;
    ema_tire_frf_config_default(&c);
    ema_frf_set *fs;
    assert_int_equal(ema_tire_frf(fd, &c, &fs, &err), EMA_EINVAL);   /* no points */
    assert_non_null(strstr(err.detail, "n_excite"));
    double a = 0;
    c.n_excite = c.n_resp = 1;
    c.excite_deg = c.resp_deg = &a;
    c.df_hz = 0;
    assert_int_equal(ema_tire_frf(fd, &c, &fs, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "df_hz"));
    assert_null(fs);
    ema_tire_fd_free(fd);
}

static const char *put(char *buf, size_t cap, const char *name, const char *text)
{
    snprintf(buf, cap, "%s/%s", tmpdir, name);
    FILE *fp = fopen(buf, "w");
    assert_non_null(fp);
    fputs(text, fp);
    fclose(fp);
    return buf;
}

static void test_json(void **state)
{
    (void)state;
    char path[512];
    ema_tire_params p, q;
    odd_params(&p);
    p.damping = EMA_TIRE_DAMPING_MODAL;
    p.zeta0 = 0.0231;
    p.zeta_same[1] = 0.0192;
    p.zeta_same[8] = 0.0376;
    p.zeta_opposite[10] = 0.0307;
    p.has_model = 1;
    p.model_solver = EMA_TIRE_SOLVER_DFT;
    p.model_segments = 2176;
    snprintf(path, sizeof path, "%s/p.json", tmpdir);
    assert_int_equal(ema_tire_params_write(path, &p, NULL), EMA_OK);
    ema_error err;
    assert_int_equal(ema_tire_params_read(path, &q, &err), EMA_OK);
    assert_int_equal(q.has_model, 1);
    assert_int_equal(q.model_solver, EMA_TIRE_SOLVER_DFT);
    assert_int_equal(q.model_segments, 2176);
    const double *pa[] = {&p.outer_diameter_m, &p.section_width_m, &p.belt_radius_m,
                          &p.pressure_pa, &p.tread_mass_kg_per_m, &p.bending_stiffness_n_m2,
                          &p.tension_n, &p.k1_n_per_m2, &p.sidewall_mass_kg_per_m,
                          &p.k2_n_per_m2, &p.alpha_per_s, &p.beta_s, &p.zeta0};
    const double *qa[] = {&q.outer_diameter_m, &q.section_width_m, &q.belt_radius_m,
                          &q.pressure_pa, &q.tread_mass_kg_per_m, &q.bending_stiffness_n_m2,
                          &q.tension_n, &q.k1_n_per_m2, &q.sidewall_mass_kg_per_m,
                          &q.k2_n_per_m2, &q.alpha_per_s, &q.beta_s, &q.zeta0};
    for (size_t i = 0; i < sizeof pa / sizeof pa[0]; i++)
        assert_close(*qa[i], *pa[i], 1e-14, 0);
    assert_int_equal(q.damping, EMA_TIRE_DAMPING_MODAL);
    for (int n = 0; n <= EMA_TIRE_MAX_N; n++) {
        assert_close(q.zeta_same[n], p.zeta_same[n], 1e-14, 0);
        assert_close(q.zeta_opposite[n], p.zeta_opposite[n], 1e-14, 0);
    }
    /* a hand-written file reads to the values it spells; no damping block means undamped */
    const char *txt = "{\"format\": \"ema-tire-1\", \"geometry\": {\"outer_diameter_m\": 1.32, "
                      "\"section_width_m\": 0.438, \"belt_radius_m\": 0.61, \"pressure_pa\": 8e5},"
                      " \"tread_mass_kg_per_m\": 19.5, \"bending_stiffness_n_m2\": 150, "
                      "\"tension_n\": 1.5e5, \"k1_n_per_m2\": 5e6, \"sidewall_mass_kg_per_m\": 8, "
                      "\"k2_n_per_m2\": 4e6}";
    put(path, sizeof path, "h.json", txt);
    assert_int_equal(ema_tire_params_read(path, &q, &err), EMA_OK);
    assert_close(q.belt_radius_m, 0.61, 0, 0);
    assert_close(q.k2_n_per_m2, 4e6, 0, 0);
    assert_close(q.alpha_per_s + q.beta_s + q.zeta0, 0.0, 0, 0);
    assert_int_equal(q.has_model, 0); /* no model object: not recorded */
    put(path, sizeof path, "bad1.json", "{\"format\": \"ema-tire-1\", \"geometry\": {");
    assert_int_equal(ema_tire_params_read(path, &q, &err), EMA_EFORMAT);
    assert_non_null(strstr(err.detail, "bad1.json"));
    put(path, sizeof path, "bad2.json", "{\"format\": \"ema-modes-1\"}");
    assert_int_equal(ema_tire_params_read(path, &q, &err), EMA_EFORMAT);
    assert_non_null(strstr(err.detail, "format"));
    char buf[1024];
    snprintf(buf, sizeof buf, "%s", txt);
    char *k = strstr(buf, "\"tension_n\"");
    memcpy(k, "\"tensiom_n\"", 11);
    put(path, sizeof path, "bad3.json", buf);
    assert_int_equal(ema_tire_params_read(path, &q, &err), EMA_EFORMAT);
    assert_non_null(strstr(err.detail, "tension_n: missing"));
    snprintf(buf, sizeof buf, "%s", txt);
    k = strstr(buf, "19.5");
    memcpy(k, "-9.5", 4);
    put(path, sizeof path, "bad4.json", buf);
    assert_int_equal(ema_tire_params_read(path, &q, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "bad4.json: tread_mass_kg_per_m"));
    snprintf(buf, sizeof buf, "%.*s, \"damping\": {\"model\": \"viscous\"}}",
             (int)strlen(txt) - 1, txt);
    put(path, sizeof path, "bad5.json", buf);
    assert_int_equal(ema_tire_params_read(path, &q, &err), EMA_EFORMAT);
    assert_non_null(strstr(err.detail, "damping.model"));
    snprintf(buf, sizeof buf,
             "%.*s, \"damping\": {\"model\": \"modal\", \"zeta_same\": [null, 2.5]}}",
             (int)strlen(txt) - 1, txt);
    put(path, sizeof path, "bad6.json", buf);
    assert_int_equal(ema_tire_params_read(path, &q, &err), EMA_EFORMAT);
    assert_non_null(strstr(err.detail, "damping.zeta_same[1]"));
    snprintf(buf, sizeof buf, "%.*s, \"model\": {\"solver\": \"dft\"}}", (int)strlen(txt) - 1,
             txt);
    put(path, sizeof path, "bad7.json", buf);
    assert_int_equal(ema_tire_params_read(path, &q, &err), EMA_EFORMAT);
    assert_non_null(strstr(err.detail, "model.n_segments"));
    snprintf(buf, sizeof buf, "%.*s, \"model\": {\"solver\": \"spectral\"}}",
             (int)strlen(txt) - 1, txt);
    put(path, sizeof path, "bad8.json", buf);
    assert_int_equal(ema_tire_params_read(path, &q, &err), EMA_EFORMAT);
    assert_non_null(strstr(err.detail, "model.solver"));
    assert_int_equal(ema_tire_params_read("/nonexistent/x.json", &q, &err), EMA_EIO);
    const char *names[] = {"p.json", "h.json", "bad1.json", "bad2.json", "bad3.json",
                           "bad4.json", "bad5.json", "bad6.json", "bad7.json", "bad8.json"};
    for (size_t i = 0; i < 10; i++) {
        snprintf(path, sizeof path, "%s/%s", tmpdir, names[i]);
        unlink(path);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_continuous_roots),
        cmocka_unit_test(test_limits),
        cmocka_unit_test(test_fd_convergence),
        cmocka_unit_test(test_dft_equals_dense),
        cmocka_unit_test(test_mass_normalisation),
        cmocka_unit_test(test_families_and_nodes),
        cmocka_unit_test(test_defaults_provenance),
        cmocka_unit_test(test_large_n),
        cmocka_unit_test(test_damping),
        cmocka_unit_test(test_sensor_mass_exact),
        cmocka_unit_test(test_frf_modal_equals_direct),
        cmocka_unit_test(test_frf_static_limit),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_json),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
