/* The identification chain of ema modes: dead FRFs left out and their DOFs kept in the shapes,
 * the route per wavenumber on a ring and on the whole set otherwise, and the uncertainty per
 * mode against the known poles of analytic models under noise. */
#include <stdint.h>
#include <string.h>
#include <unistd.h>
#include "ema_test.h"
#include "ema.h"
#include "identify_private.h"
#include "modal_testmodel.h"
#include <lapacke.h>

#define TWO_PI 6.283185307179586
#define RING 12

/* A rim-fixed ring test: RING tread points (hammer) x responses tread 1, sidewall 101 and rim
 * 201 at 0 degrees; modes of wavenumber n with tread shape at cos(n theta) and sidewall as;
 * the rim does not move. Lines 10..330 Hz by 0.25 Hz, accelerance, noise snr_db below each
 * FRF's RMS on the tread and sidewall. */
static const int ring_n[] = {0, 1, 2, 3, 4, 2, 5};
static const double ring_f[] = {62.0, 70.0, 95.0, 128.0, 166.0, 205.0, 231.0};
static const double ring_z[] = {0.02, 0.022, 0.025, 0.028, 0.03, 0.024, 0.03};
static const double ring_at[] = {0.10, 0.14, 0.14, 0.13, 0.12, 0.11, 0.12};
static const double ring_as[] = {0.07, 0.09, 0.10, 0.12, 0.14, -0.20, -0.12};
#define RING_MODES 7

static ema_frf_set *ring_test(double snr_db, uint64_t seed)
{
    const size_t nl = 1281, nf = 3 * RING;
    ema_frf_set *s = NULL;
    assert_int_equal(ema_frf_set_alloc(&s, nl, nf, 0, NULL), EMA_OK);
    s->f0_hz = 10;
    s->df_hz = 0.25;
    s->type = EMA_FRF_ACCELERANCE;
    ema_point pts[RING + 2];
    memset(pts, 0, sizeof pts);
    for (int k = 0; k < RING; k++) {
        pts[k].node = k + 1;
        strcpy(pts[k].part, "tread");
        pts[k].angle_deg = 360.0 * k / RING;
    }
    pts[RING].node = 101;
    strcpy(pts[RING].part, "sidewall");
    pts[RING].angle_deg = 0;
    pts[RING + 1].node = 201;
    strcpy(pts[RING + 1].part, "rim");
    pts[RING + 1].angle_deg = NAN;
    assert_int_equal(ema_frf_set_set_points(s, pts, RING + 2, NULL), EMA_OK);
    uint64_t st = seed;
    for (int k = 0; k < RING; k++)
        for (int o = 0; o < 3; o++) {
            size_t i = (size_t)(o + 3 * k);
            int resp = o == 0 ? 1 : o == 1 ? 101 : 201;
            s->resp_node[i] = resp;
            s->ref_node[i] = k + 1;
            s->resp_dir[i] = s->ref_dir[i] = EMA_DIR_RADIAL;
            if (resp == 201)
                continue;
            double th = TWO_PI * k / RING, pw = 0;
            for (size_t l = 0; l < nl; l++) {
                double complex iw = I * TWO_PI * ema_frf_set_freq(s, l), h = 0;
                for (size_t r = 0; r < RING_MODES; r++) {
                    double wn = TWO_PI * ring_f[r], z = ring_z[r];
                    double complex lam = -z * wn + I * wn * sqrt(1 - z * z);
                    double a = resp == 1 ? ring_at[r] : ring_as[r];
                    double complex R = a * ring_at[r] * cos(ring_n[r] * th) / (2 * I * cimag(lam));
                    h += R / (iw - lam) + conj(R) / (iw - conj(lam));
                }
                s->h[l + i * nl] = iw * iw * h;
                pw += creal(s->h[l + i * nl] * conj(s->h[l + i * nl]));
            }
            double sd = sqrt(pw / (double)nl) * pow(10, -snr_db / 20) / sqrt(2.0);
            for (size_t l = 0; l < nl; l++)
                s->h[l + i * nl] += sd * (ema_test_randn(&st) + I * ema_test_randn(&st));
        }
    return s;
}

/* Index of the identified mode nearest to the model mode r (same n when known), or SIZE_MAX. */
static size_t match(const ema_mode_set *ms, size_t r)
{
    size_t best = SIZE_MAX;
    for (size_t k = 0; k < ms->n_modes; k++) {
        if (ms->modes[k].n >= 0 && ms->modes[k].n != ring_n[r])
            continue;
        if (best == SIZE_MAX || fabs(ms->modes[k].frequency_hz - ring_f[r]) <
                                    fabs(ms->modes[best].frequency_hz - ring_f[r]))
            best = k;
    }
    return best;
}

/* The rim's FRFs are exactly zero: on the whole set without screening LSCE finds no pole at any
 * order (its polyreference problem over the responses loses rank); by default they are left
 * out, the ring is identified per wavenumber, every model mode found, and the rim stays in the
 * shapes with zero entries, listed as excluded. */
static void zero_rim(void **state)
{
    (void)state;
    ema_frf_set *s = ring_test(45, 11);
    ema_identify_config c = ema_identify_config_default();
    c.modal.band_hz[0] = 20;
    c.modal.band_hz[1] = 320;
    ema_identify_result res;
    ema_error err;
    c.screen = 0;
    c.route = EMA_ROUTE_WHOLE_SET;
    assert_int_equal(ema_identify(s, &c, &res, &err), EMA_ENODATA);
    assert_non_null(strstr(err.detail, "no physical pole"));
    c = ema_identify_config_default();
    c.modal.band_hz[0] = 20;
    c.modal.band_hz[1] = 320;
    assert_int_equal(ema_identify(s, &c, &res, &err), EMA_OK);
    const ema_mode_set *ms = res.modes;
    assert_string_equal(ms->route, "wavenumber");
    assert_int_equal(ms->ring_points, RING);
    assert_int_equal(ms->n_excluded_frfs, RING);
    for (size_t i = 0; i < ms->n_excluded_frfs; i++) {
        assert_int_equal(ms->excluded_frfs[i].resp_node, 201);
        assert_string_equal(ms->excluded_frfs[i].reason, "zero");
    }
    assert_int_equal(ms->n_excluded_dofs, 1);
    assert_int_equal(ms->excluded_dof_node[0], 201);
    assert_int_equal(res.used->n_frf, 2 * RING);
    size_t j201 = SIZE_MAX;
    for (size_t j = 0; j < ms->n_dof; j++)
        if (ms->dof_node[j] == 201)
            j201 = j;
    assert_true(j201 != SIZE_MAX);
    for (size_t r = 0; r < RING_MODES; r++) {
        size_t k = match(ms, r);
        assert_true(k != SIZE_MAX);
        assert_close(ms->modes[k].frequency_hz, ring_f[r], 2e-4, 0);
        assert_close(ms->modes[k].damping_ratio, ring_z[r], 0.03, 0);
        assert_true(ms->modes[k].shape[j201] == 0);
    }
    /* written and read back, the rim is still there */
    char dir[256], path[300];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/m.json", dir);
    assert_int_equal(ema_modes_write(path, ms, &err), EMA_OK);
    ema_mode_set *back;
    assert_int_equal(ema_modes_read(path, &back, &err), EMA_OK);
    assert_int_equal(back->n_excluded_dofs, 1);
    assert_int_equal(back->n_dof, ms->n_dof);
    ema_mode_set_free(back);
    unlink(path);
    rmdir(dir);
    ema_identify_result_free(&res);
    /* the whole set without the rim works too */
    c.route = EMA_ROUTE_WHOLE_SET;
    assert_int_equal(ema_identify(s, &c, &res, &err), EMA_OK);
    assert_string_equal(res.modes->route, "whole-set");
    assert_int_equal(res.modes->n_excluded_frfs, RING);
    ema_identify_result_free(&res);
    ema_frf_set_free(s);
}

/* Per wavenumber a fixed DOF goes out whole when at least half of its FRFs are dead (its live
 * ones with reason "row"), and stays whole otherwise (its dead ones kept, named by screening). */
static void noise_rows(void **state)
{
    (void)state;
    for (int dead = 4; dead <= 8; dead += 4) {
        ema_frf_set *s = ring_test(45, 23);
        uint64_t st = 77;
        for (size_t i = 0; i < s->n_frf; i++) {
            if (s->resp_node[i] != 201)
                continue;
            /* the rim: noise at some points, a faint smooth response at the others */
            for (size_t l = 0; l < s->n_freq; l++)
                s->h[l + i * s->n_freq] =
                    s->ref_node[i] <= dead
                        ? 1e-3 * (ema_test_randn(&st) + I * ema_test_randn(&st))
                        : 1e-3 * s->h[l + (i - 2) * s->n_freq];
        }
        ema_identify_config c = ema_identify_config_default();
        c.modal.band_hz[0] = 20;
        c.modal.band_hz[1] = 320;
        ema_identify_result res;
        ema_error err;
        assert_int_equal(ema_identify(s, &c, &res, &err), EMA_OK);
        size_t n_noise = 0, n_excl = 0;
        for (size_t i = 0; i < s->n_frf; i++) {
            n_noise += res.screen[i].verdict == EMA_FRF_NOISE;
            n_excl += res.excluded[i];
        }
        assert_int_equal(n_noise, (size_t)dead);
        const ema_mode_set *ms = res.modes;
        if (2 * dead >= RING) {
            assert_int_equal(n_excl, RING);
            assert_int_equal(ms->n_excluded_frfs, RING);
            size_t rows = 0;
            for (size_t i = 0; i < ms->n_excluded_frfs; i++)
                rows += strcmp(ms->excluded_frfs[i].reason, "row") == 0;
            assert_int_equal(rows, RING - dead);
            assert_int_equal(ms->n_excluded_dofs, 1);
        } else {
            assert_int_equal(n_excl, 0);
            assert_int_equal(ms->n_excluded_frfs, 0);
            assert_int_equal(res.used->n_frf, 3 * RING);
        }
        assert_string_equal(ms->route, "wavenumber");
        ema_identify_result_free(&res);
        ema_frf_set_free(s);
    }
}

static void routes(void **state)
{
    (void)state;
    ema_frf_set *s = ring_test(45, 5);
    ema_identify_config c = ema_identify_config_default();
    c.modal.band_hz[0] = 20;
    c.modal.band_hz[1] = 320;
    ema_identify_result res;
    ema_error err;
    /* no angles: the whole set, and the note says why */
    size_t np = s->n_points;
    s->n_points = 0;
    assert_int_equal(ema_identify(s, &c, &res, &err), EMA_OK);
    assert_string_equal(res.modes->route, "whole-set");
    assert_string_equal(res.modes->method, "lsce");
    assert_non_null(strstr(res.note, "no point angles"));
    ema_identify_result_free(&res);
    c.route = EMA_ROUTE_WAVENUMBER;
    assert_int_equal(ema_identify(s, &c, &res, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "no point angles"));
    s->n_points = np;
    /* a manual selection is on the whole set */
    double sel[2] = {62, 128};
    c.route = EMA_ROUTE_AUTO;
    c.select_hz = sel;
    c.n_select = 2;
    assert_int_equal(ema_identify(s, &c, &res, &err), EMA_OK);
    assert_string_equal(res.modes->route, "whole-set");
    assert_int_equal(res.modes->n_modes, 2);
    ema_identify_result_free(&res);
    c.route = EMA_ROUTE_WAVENUMBER;
    assert_int_equal(ema_identify(s, &c, &res, &err), EMA_EINVAL);
    /* nothing alive */
    c = ema_identify_config_default();
    memset(s->h, 0, s->n_freq * s->n_frf * sizeof *s->h);
    assert_int_equal(ema_identify(s, &c, &res, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "every one of the 36 FRFs"));
    ema_frf_set_free(s);
}

/* The uncertainty against the known poles on the whole set by LSCE (30 dB) and per wavenumber
 * by pLSCF (30 dB): over six noise seeds the error lies within 3 sigma for all but a few
 * (mode, seed) pairs and within 1 sigma for most, and sigma is not so large that it says
 * nothing (the median error is at least a tenth of sigma). */
static void uncertainty_covers_the_error(void **state)
{
    (void)state;
    for (int route = EMA_ROUTE_WAVENUMBER; route <= EMA_ROUTE_WHOLE_SET; route++) {
        size_t total = 0, in3 = 0, in1 = 0;
        double z[6 * RING_MODES];
        for (uint64_t seed = 1; seed <= 6; seed++) {
            ema_frf_set *s = ring_test(30, seed * 104729);
            ema_identify_config c = ema_identify_config_default();
            c.modal.band_hz[0] = 20;
            c.modal.band_hz[1] = 320;
            c.route = route;
            ema_identify_result res;
            ema_error err;
            assert_int_equal(ema_identify(s, &c, &res, &err), EMA_OK);
            for (size_t r = 0; r < RING_MODES; r++) {
                size_t k = match(res.modes, r);
                if (k == SIZE_MAX ||
                    fabs(res.modes->modes[k].frequency_hz / ring_f[r] - 1) > 0.002)
                    continue; /* not found: nothing to cover */
                const ema_mode *m = &res.modes->modes[k];
                double e = fabs(m->frequency_hz - ring_f[r]);
                assert_true(isfinite(m->frequency_uncertainty_hz));
                assert_true(m->frequency_uncertainty_hz > 0);
                z[total++] = e / m->frequency_uncertainty_hz;
                in3 += e <= 3 * m->frequency_uncertainty_hz;
                in1 += e <= m->frequency_uncertainty_hz;
            }
            ema_identify_result_free(&res);
            ema_frf_set_free(s);
        }
        /* median of z */
        for (size_t i = 1; i < total; i++)
            for (size_t j = i; j > 0 && z[j] < z[j - 1]; j--) {
                double t = z[j];
                z[j] = z[j - 1];
                z[j - 1] = t;
            }
        print_message("# %s: %zu modes found, %zu within 1 sigma, %zu within 3 sigma, median "
                      "error %.2f sigma\n", route == EMA_ROUTE_WAVENUMBER ? "per wavenumber"
                                                                          : "whole set",
                      total, in1, in3, z[total / 2]);
        assert_true(total >= 4 * 6);
        assert_true(in3 >= total - total / 20);
        assert_true(2 * in1 >= total);
        assert_true(z[total / 2] > 0.05);
    }
}

/* One mode found twice (two poles 0.1 % apart for a mode of 4 % damping, as a split cluster
 * gives): the LSFD of the pair is ill-conditioned and both get an uncertainty far above their
 * distance, so they are merged into one pole, which then lies on the mode. Two modes 1 % apart
 * (inside each other's half-power bandwidth at 2 %) that the data do resolve are not merged. */
/* The uncertainty's step, misfit and FRF agreement computed the direct way: per FRF the
 * model's derivatives by every pole (residues and residuals fixed), projected onto the
 * complement of the LSFD basis by a least-squares solve (dgels), summed into J^T J and J^T r;
 * the step (J^T J)^-1 J^T r, the covariance s^2 (J^T J)^-1, and per FRF and pole the 2 x 2
 * step whose scatter about the weighted mean gives the consistency. */
typedef struct direct_unc {
    double step_hz, step_damping, misfit_hz, misfit_damping, consistency;
    size_t seen;
} direct_unc;

static void direct_uncertainty(const ema_frf_set *set, const ema_lsfd_result *fit, int residuals,
                               direct_unc *out)
{
    const size_t n = fit->n_modes, nf = set->n_frf, nl = set->n_freq;
    size_t k0 = 0, N = 0;
    while (k0 < nl && ema_frf_set_freq(set, k0) < fit->band_hz[0])
        k0++;
    while (k0 + N < nl && ema_frf_set_freq(set, k0 + N) <= fit->band_hz[1])
        N++;
    const size_t rows = 2 * N, ncol = 2 * n + (residuals ? 2 : 0), P = 2 * n;
    const int q = set->type == EMA_FRF_ACCELERANCE ? 2 : set->type == EMA_FRF_MOBILITY ? 1 : 0;
    double *A = calloc(rows * ncol, sizeof *A), *Ac = calloc(rows * ncol, sizeof *Ac);
    double *D = calloc(rows * P, sizeof *D), *X = calloc(rows * P, sizeof *X);
    double *r = calloc(rows, sizeof *r), *G = calloc(P * P, sizeof *G), *g = calloc(P, sizeof *g);
    double *xs = calloc(2 * n * nf, sizeof *xs), *cs = calloc(4 * n * nf, sizeof *cs);
    assert_non_null(A), assert_non_null(Ac), assert_non_null(D), assert_non_null(X);
    assert_non_null(r), assert_non_null(G), assert_non_null(g), assert_non_null(xs);
    assert_non_null(cs);
    for (size_t k = 0; k < N; k++) {
        double complex iw = I * TWO_PI * ema_frf_set_freq(set, k0 + k), gq = cpow(iw, q);
        for (size_t j = 0; j < n; j++) {
            double complex a = 1 / (iw - fit->lambda[j]), b = 1 / (iw - conj(fit->lambda[j]));
            double complex c1 = gq * (a + b), c2 = gq * I * (a - b);
            A[k + 2 * j * rows] = creal(c1), A[N + k + 2 * j * rows] = cimag(c1);
            A[k + (2 * j + 1) * rows] = creal(c2), A[N + k + (2 * j + 1) * rows] = cimag(c2);
        }
        if (residuals) {
            double complex cl = gq / (iw * iw);
            A[k + 2 * n * rows] = creal(cl), A[N + k + 2 * n * rows] = cimag(cl);
            A[k + (2 * n + 1) * rows] = creal(gq), A[N + k + (2 * n + 1) * rows] = cimag(gq);
        }
    }
    double ss_all = 0;
    for (size_t i = 0; i < nf; i++) {
        for (size_t k = 0; k < N; k++) {
            double complex iw = I * TWO_PI * ema_frf_set_freq(set, k0 + k), gq = cpow(iw, q);
            double complex m = fit->lower[i] / (iw * iw) + fit->upper[i];
            for (size_t j = 0; j < n; j++) {
                double complex R = fit->residue[i + j * nf], l = fit->lambda[j];
                double complex a = 1 / (iw - l), b = 1 / (iw - conj(l));
                m += R * a + conj(R) * b;
                /* d/dRe(l) and d/dIm(l) of R a + conj(R) b, times (i w)^q */
                double complex da = gq * (R * a * a + conj(R) * b * b);
                double complex db = gq * I * (R * a * a - conj(R) * b * b);
                D[k + 2 * j * rows] = creal(da), D[N + k + 2 * j * rows] = cimag(da);
                D[k + (2 * j + 1) * rows] = creal(db), D[N + k + (2 * j + 1) * rows] = cimag(db);
            }
            double complex e = set->h[k0 + k + i * nl] - gq * m;
            r[k] = creal(e), r[N + k] = cimag(e);
        }
        /* D <- D - A A^+ D */
        memcpy(Ac, A, rows * ncol * sizeof *A);
        memcpy(X, D, rows * P * sizeof *D);
        assert_int_equal(LAPACKE_dgels(LAPACK_COL_MAJOR, 'N', (lapack_int)rows, (lapack_int)ncol,
                                       (lapack_int)P, Ac, (lapack_int)rows, X, (lapack_int)rows),
                         0);
        for (size_t c = 0; c < P; c++)
            for (size_t k = 0; k < rows; k++) {
                double t = 0;
                for (size_t j = 0; j < ncol; j++)
                    t += A[k + j * rows] * X[j + c * rows];
                D[k + c * rows] -= t;
            }
        double ss = 0;
        for (size_t k = 0; k < rows; k++)
            ss += r[k] * r[k];
        ss_all += ss;
        double s2 = ss / (double)(rows - ncol);
        for (size_t a = 0; a < P; a++) {
            for (size_t k = 0; k < rows; k++)
                g[a] += D[k + a * rows] * r[k];
            for (size_t b = 0; b < P; b++)
                for (size_t k = 0; k < rows; k++)
                    G[a + b * P] += D[k + a * rows] * D[k + b * rows];
        }
        for (size_t j = 0; j < n; j++) { /* this FRF, this pole: x = M^-1 v, C = s2 M^-1 */
            double M[4] = {0, 0, 0, 0}, v[2] = {0, 0};
            for (size_t k = 0; k < rows; k++)
                for (int u = 0; u < 2; u++) {
                    v[u] += D[k + (2 * j + u) * rows] * r[k];
                    for (int w = 0; w < 2; w++)
                        M[u + 2 * w] += D[k + (2 * j + u) * rows] * D[k + (2 * j + w) * rows];
                }
            double det = M[0] * M[3] - M[1] * M[2];
            double *x = xs + 2 * (j + i * n), *c = cs + 4 * (j + i * n);
            x[0] = (M[3] * v[0] - M[2] * v[1]) / det, x[1] = (M[0] * v[1] - M[1] * v[0]) / det;
            c[0] = s2 * M[3] / det, c[1] = -s2 * M[1] / det, c[2] = -s2 * M[2] / det,
            c[3] = s2 * M[0] / det;
        }
    }
    /* step and covariance: G^-1 by dgesv on the identity */
    double *Gi = calloc(P * P, sizeof *Gi);
    lapack_int *ipiv = calloc(P, sizeof *ipiv);
    assert_non_null(Gi), assert_non_null(ipiv);
    for (size_t a = 0; a < P; a++)
        Gi[a + a * P] = 1;
    assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, (lapack_int)P, (lapack_int)P, G,
                                   (lapack_int)P, ipiv, Gi, (lapack_int)P), 0);
    double s2 = ss_all / (double)(nf * (rows - ncol) - P);
    for (size_t j = 0; j < n; j++) {
        double complex l = fit->lambda[j];
        double a = creal(l), b = cimag(l), m = cabs(l);
        double gf[2] = {a / (m * TWO_PI), b / (m * TWO_PI)};
        double gz[2] = {-1 / m + a * a / (m * m * m), a * b / (m * m * m)};
        double st[2] = {0, 0};
        for (int u = 0; u < 2; u++)
            for (size_t c = 0; c < P; c++)
                st[u] += Gi[2 * j + u + c * P] * g[c];
        double vf = 0, vz = 0;
        for (int u = 0; u < 2; u++)
            for (int w = 0; w < 2; w++) {
                double cuw = Gi[2 * j + u + (2 * j + w) * P];
                vf += gf[u] * cuw * gf[w], vz += gz[u] * cuw * gz[w];
            }
        out[j].step_hz = fabs(gf[0] * st[0] + gf[1] * st[1]);
        out[j].step_damping = fabs(gz[0] * st[0] + gz[1] * st[1]);
        out[j].misfit_hz = sqrt(s2 * vf);
        out[j].misfit_damping = sqrt(s2 * vz);
        /* weighted mean of the single-FRF steps (weights C^-1), chi^2 about it over the FRFs
         * with at least 1e-4 of the best one's information */
        double W[4] = {0, 0, 0, 0}, Wx[2] = {0, 0}, wmax = 0;
        for (size_t i = 0; i < nf; i++) {
            const double *c = cs + 4 * (j + i * n), *x = xs + 2 * (j + i * n);
            double dc = c[0] * c[3] - c[1] * c[2];
            double wi[4] = {c[3] / dc, -c[1] / dc, -c[2] / dc, c[0] / dc};
            for (int t = 0; t < 4; t++)
                W[t] += wi[t];
            Wx[0] += wi[0] * x[0] + wi[2] * x[1], Wx[1] += wi[1] * x[0] + wi[3] * x[1];
            wmax = fmax(wmax, 1 / c[0]);
        }
        double dw = W[0] * W[3] - W[1] * W[2];
        double mean[2] = {(W[3] * Wx[0] - W[2] * Wx[1]) / dw, (W[0] * Wx[1] - W[1] * Wx[0]) / dw};
        double c2 = 0;
        size_t seen = 0;
        for (size_t i = 0; i < nf; i++) {
            const double *c = cs + 4 * (j + i * n), *x = xs + 2 * (j + i * n);
            double dc = c[0] * c[3] - c[1] * c[2];
            double wi[4] = {c[3] / dc, -c[1] / dc, -c[2] / dc, c[0] / dc};
            if (wi[0] < 1e-4 * wmax)
                continue;
            double e[2] = {x[0] - mean[0], x[1] - mean[1]};
            c2 += e[0] * (wi[0] * e[0] + wi[2] * e[1]) + e[1] * (wi[1] * e[0] + wi[3] * e[1]);
            seen++;
        }
        out[j].seen = seen;
        out[j].consistency = sqrt(c2 / (2.0 * (double)(seen - 1)));
    }
    free(A), free(Ac), free(D), free(X), free(r), free(G), free(g), free(xs), free(cs);
    free(Gi), free(ipiv);
}

static int close_to(double a, double b, double rel, double abs_tol)
{
    return fabs(a - b) <= rel * fmax(fabs(a), fabs(b)) + abs_tol;
}

/* ema_pole_uncertainty's step, misfit and consistency (which project the derivatives once for
 * every FRF) against the direct computation above: the analytic six-mode model (the pair 0.5 %
 * apart), 40 and 30 dB, two seeds each, LSCE poles, with and without residuals. Measured:
 * within 1e-12 relative. */
static void uncertainty_direct_reference(void **state)
{
    (void)state;
    test_model m = tm_default();
    double worst = 0;
    for (int c = 0; c < 4; c++) {
        ema_frf_set *s = tm_make(&m, 0, 0.25, 1601, EMA_FRF_ACCELERANCE, c < 2 ? 40 : 30, 0,
                                 7101 + (uint64_t)c);
        assert_non_null(s);
        ema_modal_config cfg = ema_modal_config_default();
        cfg.band_hz[0] = 20;
        cfg.band_hz[1] = 330;
        ema_stab_diagram *d = NULL;
        double complex *lam = NULL;
        size_t n = 0;
        ema_error err;
        assert_int_equal(ema_lsce_poles(s, &cfg, &d, &err), EMA_OK);
        assert_int_equal(ema_stab_select(d, NULL, &lam, &n, &err), EMA_OK);
        assert_true(n >= 6);
        int residuals = c % 2 == 0;
        ema_lsfd_result *fit = NULL;
        assert_int_equal(ema_lsfd_fit(s, cfg.band_hz, lam, n, residuals, &fit, &err), EMA_OK);
        ema_pole_uncertainty_result *u = calloc(n, sizeof *u);
        direct_unc *ref = calloc(n, sizeof *ref);
        assert_non_null(u), assert_non_null(ref);
        assert_int_equal(ema_pole_uncertainty(s, fit, d, residuals, u, &err), EMA_OK);
        direct_uncertainty(s, fit, residuals, ref);
        for (size_t j = 0; j < n; j++) {
            const double got[5] = {u[j].step_hz, u[j].step_damping, u[j].misfit_hz,
                                   u[j].misfit_damping, u[j].consistency};
            const double want[5] = {ref[j].step_hz, ref[j].step_damping, ref[j].misfit_hz,
                                    ref[j].misfit_damping, ref[j].consistency};
            for (int t = 0; t < 5; t++) {
                double e = fabs(got[t] - want[t]) / fmax(fabs(want[t]), 1e-300);
                if (!close_to(got[t], want[t], 1e-8, t % 2 ? 1e-15 : 1e-12))
                    fail_msg("case %d, pole %zu (%.3f Hz), quantity %d: %.12g, direct %.12g", c,
                             j, cabs(lam[j]) / TWO_PI, t, got[t], want[t]);
                worst = fmax(worst, e);
            }
            assert_int_equal(u[j].n_frf_seen, ref[j].seen);
        }
        free(u), free(ref), free(lam);
        ema_lsfd_result_free(fit);
        ema_stab_diagram_free(d);
        ema_frf_set_free(s);
    }
    print_message("# worst relative difference from the direct computation: %.2g\n", worst);
}

static void duplicate_poles_merged(void **state)
{
    (void)state;
    static const double f[3] = {100.0, 101.0, 150.0}, z[3] = {0.02, 0.02, 0.04};
    static const double a[2][3] = {{1.0, 0.6, 0.8}, {0.5, -0.9, 0.7}};
    ema_frf_set *s = NULL;
    assert_int_equal(ema_frf_set_alloc(&s, 1201, 2, 0, NULL), EMA_OK);
    s->f0_hz = 50;
    s->df_hz = 0.125;
    s->type = EMA_FRF_RECEPTANCE;
    double complex lam[3];
    for (int r = 0; r < 3; r++)
        lam[r] = TWO_PI * f[r] * (-z[r] + I * sqrt(1 - z[r] * z[r]));
    uint64_t st = 31;
    for (size_t i = 0; i < 2; i++) {
        s->resp_node[i] = (int)i + 1;
        s->ref_node[i] = 1;
        double pw = 0;
        for (size_t l = 0; l < s->n_freq; l++) {
            double complex iw = I * TWO_PI * ema_frf_set_freq(s, l), h = 0;
            for (int r = 0; r < 3; r++) {
                double complex R = a[i][r] / (2 * I * cimag(lam[r]));
                h += R / (iw - lam[r]) + conj(R) / (iw - conj(lam[r]));
            }
            s->h[l + i * s->n_freq] = h;
            pw += creal(h * conj(h));
        }
        double sd = sqrt(pw / (double)s->n_freq) * 1e-2 / sqrt(2.0); /* 40 dB */
        for (size_t l = 0; l < s->n_freq; l++)
            s->h[l + i * s->n_freq] += sd * (ema_test_randn(&st) + I * ema_test_randn(&st));
    }
    double band[2] = {60, 190};
    ema_lsfd_result *fit;
    ema_pole_uncertainty_result *u;
    size_t merged, n = 3;
    double complex p[4] = {lam[0], lam[1], lam[2]};
    ema_error err;
    assert_int_equal(ema_identify_fit_poles(s, band, p, &n, 1, NULL, &fit, &u, &merged, &err),
                     EMA_OK);
    assert_int_equal(merged, 0);
    assert_int_equal(n, 3);
    assert_true(u[0].frequency_hz < 0.1 && u[1].frequency_hz < 0.1);
    ema_lsfd_result_free(fit);
    free(u);
    p[0] = lam[0], p[1] = lam[1], p[2] = lam[2] * 0.9995, p[3] = lam[2] * 1.0005;
    n = 4;
    assert_int_equal(ema_identify_fit_poles(s, band, p, &n, 1, NULL, &fit, &u, &merged, &err),
                     EMA_OK);
    assert_int_equal(merged, 1);
    assert_int_equal(n, 3);
    assert_int_equal(fit->n_modes, 3);
    assert_close(cabs(p[2]) / TWO_PI, 150.0, 1e-5, 0);
    assert_close(cabs(fit->residue[0 + 2 * 2]), /* FRF 0, mode 2: the analytic residue */
                 a[0][2] / (2 * cimag(lam[2])), 0.01, 0);
    print_message("# merged: %.4f Hz, sigma %.4f Hz\n", cabs(p[2]) / TWO_PI, u[2].frequency_hz);
    ema_lsfd_result_free(fit);
    free(u);
    ema_frf_set_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(zero_rim),
        cmocka_unit_test(noise_rows),
        cmocka_unit_test(routes),
        cmocka_unit_test(uncertainty_covers_the_error),
        cmocka_unit_test(duplicate_poles_merged),
        cmocka_unit_test(uncertainty_direct_reference),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
