/* Least-squares complex exponential (LSCE) pole estimation over a range of model orders, on the
 * band's own time step, with one QR factorisation reused for every order. See docs/modal.md. */
#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ema/modal.h"
#include "fftw_private.h"
#include "internal.h"
#include "modal_private.h"

#define TWO_PI 6.283185307179586

/* Response x reference grid of the set, when complete: resp_of[i], ref_of[i] per FRF. */
typedef struct grid {
    size_t n_resp, n_ref;
    size_t *resp_of, *ref_of;
} grid;

static int same_dof(int n1, int d1, int n2, int d2)
{
    return n1 == n2 && d1 == d2;
}

/* Find the grid; returns 1 when every (response, reference) pair appears exactly once. */
static int find_grid(const ema_frf_set *s, grid *g)
{
    size_t n = s->n_frf;
    g->n_resp = g->n_ref = 0;
    for (size_t i = 0; i < n; i++) {
        size_t r = 0, q = 0;
        for (r = 0; r < i; r++)
            if (same_dof(s->resp_node[i], s->resp_dir[i], s->resp_node[r], s->resp_dir[r]))
                break;
        g->resp_of[i] = r < i ? g->resp_of[r] : g->n_resp++;
        for (q = 0; q < i; q++)
            if (same_dof(s->ref_node[i], s->ref_dir[i], s->ref_node[q], s->ref_dir[q]))
                break;
        g->ref_of[i] = q < i ? g->ref_of[q] : g->n_ref++;
    }
    if (g->n_resp * g->n_ref != n)
        return 0;
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < i; j++)
            if (g->resp_of[i] == g->resp_of[j] && g->ref_of[i] == g->ref_of[j])
                return 0;
    return 1;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* CPU seconds of the process (every thread: LAPACK may run threads of its own). */
static double cpu_now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Solve the m x m system A X = B in place (A overwritten by its LU factors, B by X; column
 * major, leading dimension m, partial pivoting). Returns 0, or -1 when A is singular. */
static int small_solve(double complex *A, double complex *B, size_t m)
{
    for (size_t k = 0; k < m; k++) {
        size_t piv = k;
        for (size_t i = k + 1; i < m; i++)
            if (fabs(creal(A[i + k * m])) + fabs(cimag(A[i + k * m])) >
                fabs(creal(A[piv + k * m])) + fabs(cimag(A[piv + k * m])))
                piv = i;
        if (!(fabs(creal(A[piv + k * m])) + fabs(cimag(A[piv + k * m])) > 0))
            return -1;
        if (piv != k)
            for (size_t j = 0; j < m; j++) {
                double complex t = A[k + j * m];
                A[k + j * m] = A[piv + j * m], A[piv + j * m] = t;
                t = B[k + j * m];
                B[k + j * m] = B[piv + j * m], B[piv + j * m] = t;
            }
        for (size_t i = k + 1; i < m; i++) {
            double complex f = A[i + k * m] / A[k + k * m];
            for (size_t j = k + 1; j < m; j++)
                A[i + j * m] -= f * A[k + j * m];
            for (size_t j = 0; j < m; j++)
                B[i + j * m] -= f * B[k + j * m];
        }
    }
    for (size_t j = 0; j < m; j++)
        for (size_t k = m; k-- > 0;) {
            double complex acc = B[k + j * m];
            for (size_t i = k + 1; i < m; i++)
                acc -= A[k + i * m] * B[i + j * m];
            B[k + j * m] = acc / A[k + k * m];
        }
    return 0;
}

/* Newton correction f/f' of f(w) = det P(w), P(w) = w^p I - sum_j B_j w^(p-j) (the monic
 * matrix polynomial whose roots are the eigenvalues of the block companion matrix with first
 * block row [B_1 .. B_p]). nb: the blocks -B_1 .. -B_p, each m x m column major, contiguous.
 * For |w| > 1 the reversed polynomial R(u) = I - sum_j B_j u^j, u = 1/w, is evaluated instead
 * (P(w) = w^p R(u)), so that no power of w overflows. Returns 0 when P(w) is singular (w is a
 * root to working precision). ws: 4 m^2 entries. */
static double complex newton_step(double complex w, const double complex *nb, size_t p,
                                  size_t m, double complex *ws)
{
    const size_t mm = m * m;
    double complex *Q = ws, *D = ws + mm, *Qc = ws + 2 * mm, *X = ws + 3 * mm;
    const int rev = creal(w) * creal(w) + cimag(w) * cimag(w) > 1;
    const double complex x = rev ? 1.0 / w : w;
    /* Horner over the coefficients from the highest power down: D = D x + Q, Q = Q x + A_k.
     * Forward (in w): I, -B_1, .., -B_p. Reversed (in u): -B_p, .., -B_1, I. */
    memset(Q, 0, 2 * mm * sizeof *Q);
    const double xr = creal(x), xi = cimag(x);
    for (size_t k = 0; k <= p; k++) {
        size_t j = rev ? p - k : k; /* coefficient -B_j, or the identity for j = 0 */
        const double complex *c = j ? nb + (j - 1) * mm : NULL;
        for (size_t i = 0; i < mm; i++) {
            /* complex products written out: no checks for infinities in the inner loop */
            double qr = creal(Q[i]), qi = cimag(Q[i]), dr = creal(D[i]), di = cimag(D[i]);
            double ndr = dr * xr - di * xi + qr, ndi = dr * xi + di * xr + qi;
            double nqr = qr * xr - qi * xi, nqi = qr * xi + qi * xr;
            if (c)
                nqr += creal(c[i]), nqi += cimag(c[i]);
            else if (i % (m + 1) == 0)
                nqr += 1;
            D[i] = ndr + I * ndi;
            Q[i] = nqr + I * nqi;
        }
    }
    /* trace(Q^-1 D) = d/dx log det Q(x) */
    double complex tr;
    if (m == 1) {
        if (Q[0] == 0)
            return 0;
        tr = D[0] / Q[0];
    } else {
        memcpy(Qc, Q, mm * sizeof *Qc);
        memcpy(X, D, mm * sizeof *X);
        if (small_solve(Qc, X, m))
            return 0;
        tr = 0;
        for (size_t i = 0; i < m; i++)
            tr += X[i + i * m];
    }
    /* d/dw log det P(w): forward tr; reversed p m / w - tr / w^2 */
    double complex g = rev ? ((double)(p * m) - tr * x) * x : tr;
    return g != 0 ? 1.0 / g : 0;
}

/* Roots of P(w) (see newton_step) by the Ehrlich-Aberth iteration (simultaneous Newton steps
 * with mutual repulsion; Bini and Noferini 2013 for matrix polynomials) from the initial
 * estimates in w (n = p m of them), updated in place. done: n bytes, last: n doubles, ws: 4 m^2
 * entries of workspace. Returns 0 when every estimate converged, else -1 (the caller then
 * takes the eigenvalues of the companion matrix). */
static int aberth_roots(double complex *w, size_t n, const double complex *nb, size_t p,
                        size_t m, unsigned char *done, double *last, double complex *ws)
{
    memset(done, 0, n);
    size_t left = n;
    for (size_t k = 0; k < n; k++)
        last[k] = INFINITY;
    for (int it = 0; it < 100 && left > 0; it++) {
        for (size_t k = 0; k < n; k++) {
            if (done[k])
                continue;
            double complex nk = newton_step(w[k], nb, p, m, ws);
            if (nk == 0) {
                done[k] = 1, left--;
                continue;
            }
            double sr = 0, si = 0, wkr = creal(w[k]), wki = cimag(w[k]);
            for (size_t j = 0; j < n; j++) {
                if (j == k)
                    continue;
                double dr = wkr - creal(w[j]), di = wki - cimag(w[j]), d2 = dr * dr + di * di;
                if (d2 > 0)
                    sr += dr / d2, si -= di / d2; /* 1 / (w_k - w_j) */
            }
            double complex den = 1.0 - nk * (sr + I * si);
            double complex step = den != 0 ? nk / den : nk;
            if (!isfinite(creal(step)) || !isfinite(cimag(step)))
                return -1;
            w[k] -= step;
            /* Converged: a correction at rounding level, or (a root in a cluster, whose
             * attainable accuracy is lower) a correction below 1e-6 |w| that no longer
             * shrinks; 1e-6 of w is 1e-6 / dt rad/s, far below any pole's uncertainty. */
            double a2 = creal(step) * creal(step) + cimag(step) * cimag(step);
            double r2 = creal(w[k]) * creal(w[k]) + cimag(w[k]) * cimag(w[k]);
            if (a2 <= 1e-26 * r2 || (a2 <= 1e-12 * r2 && a2 > 0.25 * last[k]))
                done[k] = 1, left--;
            last[k] = a2;
        }
    }
    for (size_t k = 0; k < n; k++)
        if (!isfinite(creal(w[k])) || !isfinite(cimag(w[k])))
            return -1;
    return left == 0 ? 0 : -1;
}

int ema_lsce_aberth(double complex *w, const double complex *C, size_t ldc, size_t p, size_t m)
{
    size_t n = p * m;
    double complex *nb = malloc(n * m * sizeof *nb), *ws = malloc(4 * m * m * sizeof *ws);
    unsigned char *done = malloc(n ? n : 1);
    double *last = malloc((n ? n : 1) * sizeof *last);
    int rc = -1;
    if (nb && ws && done && last) {
        for (size_t j = 0; j < p; j++)
            for (size_t b = 0; b < m; b++)
                for (size_t a = 0; a < m; a++)
                    nb[j * m * m + a + b * m] = -C[(j * m + a) + b * ldc];
        rc = aberth_roots(w, n, nb, p, m, done, last, ws);
    }
    free(nb), free(ws), free(done), free(last);
    return rc;
}

/* Mode vectors of the P poles z (per sample) from the virtual impulse responses y
 * (L samples x nv columns, leading dimension L): least squares y[t] = sum_r c_r z_r^t over the
 * first rows samples, columns scaled to unit norm. vec: P x nv, pole r at r * nv. a, b: rows x P
 * and rows x nv; work: lwork entries for zgels. */
static void mode_vectors(const double complex *z, size_t P, const double complex *y, size_t L,
                         size_t nv, double complex *a, double complex *b, double complex *vec,
                         double complex *work, size_t lwork)
{
    size_t rows = 4 * P + 16;
    if (rows > L)
        rows = L;
    memset(vec, 0, P * nv * sizeof *vec);
    if (rows < P || P == 0)
        return;
    for (size_t r = 0; r < P; r++) {
        double complex zr = z[r], w = 1;
        double nrm = 0;
        for (size_t t = 0; t < rows; t++) {
            a[t + r * rows] = w;
            nrm += creal(w) * creal(w) + cimag(w) * cimag(w);
            w *= zr;
        }
        nrm = sqrt(nrm);
        double sc = nrm > 0 && isfinite(nrm) ? 1.0 / nrm : 1;
        for (size_t t = 0; t < rows; t++)
            a[t + r * rows] *= sc;
    }
    for (size_t c = 0; c < nv; c++)
        memcpy(b + c * rows, y + c * L, rows * sizeof *b);
    lapack_int info = LAPACKE_zgels_work(LAPACK_COL_MAJOR, 'N', (lapack_int)rows, (lapack_int)P,
                                         (lapack_int)nv, a, (lapack_int)rows, b, (lapack_int)rows,
                                         work, (lapack_int)lwork);
    if (info == 0)
        for (size_t r = 0; r < P; r++)
            for (size_t c = 0; c < nv; c++)
                vec[r * nv + c] = b[r + c * rows];
}

/* The poles of every order; companion_only: the roots of every order by zgeev, never by the
 * Ehrlich-Aberth iteration (the reference for the tests). */
static ema_status lsce_poles(const ema_frf_set *set, const ema_modal_config *cfg_in,
                             ema_stab_diagram **out, ema_lsce_timing *tm, int companion_only,
                             ema_error *err)
{
    ema_modal_config cfg = cfg_in ? *cfg_in : ema_modal_config_default();
    ema_lsce_timing tmr;
    memset(&tmr, 0, sizeof tmr);
    double t0 = now_s(), t1, c0 = cpu_now_s(), c1;
    *out = NULL;
    if (tm)
        *tm = tmr;
    ema_status st = ema_modal_config_check(&cfg, err);
    if (st)
        return st;
    size_t k0, N;
    if ((st = ema_modal_band_lines(set, cfg.band_hz, 8, &k0, &N, err)))
        return st;
    const size_t nf = set->n_frf;
    const double df = set->df_hz, dt = 1.0 / ((double)N * df);
    const double w_lo = TWO_PI * ema_frf_set_freq(set, k0);

    /* Arrangement: m references per response when polyreference applies, else m = 1. */
    grid g;
    g.resp_of = ema_calloc(nf, sizeof *g.resp_of);
    g.ref_of = ema_calloc(nf, sizeof *g.ref_of);
    if (!g.resp_of || !g.ref_of) {
        free(g.resp_of), free(g.ref_of);
        return ema_fail(err, EMA_ENOMEM, "LSCE: out of memory");
    }
    size_t m = 1, n_resp = nf;
    if (cfg.polyreference && find_grid(set, &g) && g.n_ref > 1 && g.n_resp > 1) {
        /* By reciprocity (H_ij = H_ji) either side of the grid can be the matrix dimension:
         * the smaller one is, the larger one gives the rows (a roving hammer over many points
         * with a few accelerometers has its responses as the polyreference dimension). */
        if (g.n_resp < g.n_ref) {
            size_t *t = g.resp_of;
            g.resp_of = g.ref_of;
            g.ref_of = t;
            size_t tn = g.n_resp;
            g.n_resp = g.n_ref;
            g.n_ref = tn;
        }
        m = g.n_ref;
        n_resp = g.n_resp;
    } else {
        for (size_t i = 0; i < nf; i++)
            g.resp_of[i] = i, g.ref_of[i] = 0;
    }

    size_t skip = (size_t)cfg.ir_skip;
    size_t used = (size_t)floor(cfg.ir_fraction * (double)N);
    size_t pmax = (size_t)cfg.order_max;
    if (used <= skip + pmax + 1) {
        free(g.resp_of), free(g.ref_of);
        return ema_fail(err, EMA_EINVAL,
                        "LSCE: %zu lines give %zu impulse-response samples: too few for model "
                        "order %zu (lower --order-max or widen the band)",
                        N, used > skip ? used - skip : 0, pmax);
    }
    size_t L = used - skip; /* samples used per impulse response */

    double complex *ir = NULL, *G = NULL, *U = NULL, *Y = NULL, *A = NULL, *va = NULL,
                   *vb = NULL, *vec = NULL, *comp = NULL, *z = NULL, *lam = NULL, *C = NULL,
                   *zin = NULL, *vin = NULL, *wr = NULL, *ws = NULL, *nb = NULL,
                   *vwork = NULL;
    double *sv = NULL, *superb = NULL, *last = NULL;
    size_t *idx = NULL;
    unsigned char *done_flag = NULL;
    ema_diag_builder bld = {0};
    lapack_complex_double *tau = NULL;

    /* Impulse responses: h[n] = (1/N) sum_k H(f_lo + k df) e^{+2 pi i k n / N}, n = 0..N-1. */
    ir = fftw_malloc(N * nf * sizeof *ir);
    if (!ir) {
        st = ema_fail(err, EMA_ENOMEM, "LSCE: out of memory");
        goto done;
    }
    {
        int nn = (int)N;
        ema_fftw_lock();
        fftw_plan plan = fftw_plan_many_dft(1, &nn, (int)nf, ir, NULL, 1, nn, ir, NULL, 1, nn,
                                            FFTW_BACKWARD, FFTW_ESTIMATE);
        ema_fftw_unlock();
        if (!plan) {
            st = ema_fail(err, EMA_EINTERNAL, "LSCE: FFTW plan failed");
            goto done;
        }
        for (size_t i = 0; i < nf; i++)
            for (size_t k = 0; k < N; k++)
                ir[k + i * N] = set->h[k0 + k + i * set->n_freq] / (double)N;
        fftw_execute(plan);
        ema_fftw_lock();
        fftw_destroy_plan(plan);
        ema_fftw_unlock();
    }
    t1 = now_s(), tmr.ir_s = t1 - t0, t0 = t1;
    c1 = cpu_now_s(), tmr.ir_cpu_s = c1 - c0, c0 = c1;

    /* Per response a column of L*m values (reference blocks of L samples); virtual responses by
     * SVD when there are more than max_virtual. */
    size_t Lm = L * m;
    G = ema_calloc(Lm * n_resp, sizeof *G);
    if (!G) {
        st = ema_fail(err, EMA_ENOMEM, "LSCE: out of memory");
        goto done;
    }
    for (size_t i = 0; i < nf; i++)
        memcpy(G + g.resp_of[i] * Lm + g.ref_of[i] * L, ir + i * N + skip, L * sizeof *G);
    size_t K = n_resp;
    if (n_resp > (size_t)cfg.max_virtual) {
        size_t mn = n_resp < Lm ? n_resp : Lm;
        sv = ema_calloc(mn, sizeof *sv);
        superb = ema_calloc(mn, sizeof *superb);
        U = ema_calloc(Lm * mn, sizeof *U);
        if (!sv || !superb || !U) {
            st = ema_fail(err, EMA_ENOMEM, "LSCE: out of memory");
            goto done;
        }
        lapack_int info = LAPACKE_zgesvd(LAPACK_COL_MAJOR, 'S', 'N', (lapack_int)Lm,
                                         (lapack_int)n_resp, G, (lapack_int)Lm, sv, U,
                                         (lapack_int)Lm, NULL, 1, superb);
        if (info != 0) {
            st = ema_fail(err, info < 0 ? EMA_EINTERNAL : EMA_ENOCONV,
                          "LSCE: SVD of the impulse responses failed (info %d)", (int)info);
            goto done;
        }
        K = (size_t)cfg.max_virtual < mn ? (size_t)cfg.max_virtual : mn;
        while (K > 1 && sv[K - 1] <= 1e-13 * sv[0])
            K--;
        for (size_t j = 0; j < K; j++)
            for (size_t t = 0; t < Lm; t++)
                U[t + j * Lm] *= sv[j];
        Y = U;
        U = NULL;
    } else {
        Y = G;
        G = NULL;
    }
    t1 = now_s(), tmr.virtual_s = t1 - t0, t0 = t1;
    c1 = cpu_now_s(), tmr.virtual_cpu_s = c1 - c0, c0 = c1;

    /* One least-squares matrix for the highest order, predicting backward in time: for every
     * virtual response v and sample s (0 <= s < L - p_max), the row
     * [y_v[s+1]^T ... y_v[s+p]^T | y_v[s]^T] (each y^T is 1 x m). The target column is the
     * same at every order, so the order-p problem is the leading p m columns over these rows;
     * the samples that are never a target are the last p_max, where a damped response has
     * decayed into the noise (predicting forward, the first p_max would be lost, and with them
     * every mode that decays within them). The backward predictor's noise roots lie outside
     * the unit circle (Kumaresan and Tufts 1982), so they are not taken for physical poles.
     * docs/modal.md gives the measurements. */
    size_t cols = pmax * m + m, rows = K * (L - pmax);
    if (rows < cols + pmax * m) {
        st = ema_fail(err, EMA_EINVAL,
                      "LSCE: %zu equations for %zu unknowns at order %zu: widen the band or "
                      "lower --order-max", rows, pmax * m, pmax);
        goto done;
    }
    A = ema_calloc(rows * cols, sizeof *A);
    tau = ema_calloc(cols, sizeof *tau);
    if (!A || !tau) {
        st = ema_fail(err, EMA_ENOMEM, "LSCE: %zu x %zu least-squares matrix: out of memory",
                      rows, cols);
        goto done;
    }
    for (size_t v = 0; v < K; v++)
        for (size_t q = 0; q < m; q++) {
            const double complex *yv = Y + v * Lm + q * L;
            for (size_t j = 1; j <= pmax; j++) {
                double complex *col = A + v * (L - pmax) + ((j - 1) * m + q) * rows;
                memcpy(col, yv + j, (L - pmax) * sizeof *col);
            }
            memcpy(A + v * (L - pmax) + (pmax * m + q) * rows, yv, (L - pmax) * sizeof *A);
        }
    lapack_int info = LAPACKE_zgeqrf(LAPACK_COL_MAJOR, (lapack_int)rows, (lapack_int)cols, A,
                                     (lapack_int)rows, tau);
    if (info != 0) {
        st = ema_fail(err, EMA_EINTERNAL, "LSCE: QR failed (info %d)", (int)info);
        goto done;
    }
    /* Numerical rank of the regressor: orders above it are not computed. A column counts when
     * the part of it that the previous columns do not explain, |R_jj|, is above 1e-12 of its
     * norm (the norm of column j of R): the later lags hold the later, weaker samples, so a
     * threshold relative to the first column would stop at orders that the data still carry. */
    size_t rank = 0;
    while (rank < pmax * m) {
        double nrm = 0;
        for (size_t i = 0; i <= rank; i++)
            nrm += creal(A[i + rank * rows] * conj(A[i + rank * rows]));
        if (!(cabs(A[rank + rank * rows]) > 1e-12 * sqrt(nrm)))
            break;
        rank++;
    }
    t1 = now_s(), tmr.qr_s = t1 - t0, t0 = t1;
    c1 = cpu_now_s(), tmr.qr_cpu_s = c1 - c0, c0 = c1;

    size_t Pmax = pmax * m, nv = K * m;
    size_t vrows = 4 * Pmax + 16 < L ? 4 * Pmax + 16 : L;
    comp = ema_calloc(Pmax * Pmax, sizeof *comp);
    z = ema_calloc(Pmax, sizeof *z);
    lam = ema_calloc(Pmax, sizeof *lam);
    vec = ema_calloc(Pmax * nv, sizeof *vec);
    va = ema_calloc(vrows * Pmax, sizeof *va);
    vb = ema_calloc(vrows * nv, sizeof *vb);
    C = ema_calloc(Pmax * m, sizeof *C);
    zin = ema_calloc(Pmax, sizeof *zin);
    vin = ema_calloc(Pmax * nv, sizeof *vin);
    idx = ema_calloc(Pmax, sizeof *idx);
    wr = ema_calloc(Pmax, sizeof *wr);
    last = ema_calloc(Pmax, sizeof *last);
    done_flag = ema_calloc(Pmax, 1);
    ws = ema_calloc(4 * m * m, sizeof *ws);
    nb = ema_calloc(Pmax * m, sizeof *nb);
    /* zgels workspace for the largest mode-vector problem (vrows x Pmax, nv right sides) */
    size_t vlwork = 0;
    {
        double complex q;
        if (va && vb &&
            LAPACKE_zgels_work(LAPACK_COL_MAJOR, 'N', (lapack_int)vrows,
                               (lapack_int)(Pmax < vrows ? Pmax : vrows), (lapack_int)nv, va,
                               (lapack_int)vrows, vb, (lapack_int)vrows, &q, -1) == 0)
            vlwork = (size_t)creal(q);
        size_t mn = vrows < Pmax ? vrows : Pmax;
        if (vlwork < mn + (mn > nv ? mn : nv))
            vlwork = mn + (mn > nv ? mn : nv);
        vwork = ema_calloc(vlwork, sizeof *vwork);
    }
    const double band_lo = ema_frf_set_freq(set, k0), band_hi = ema_frf_set_freq(set, k0 + N - 1);
    if (!vwork || !comp || !z || !lam || !vec || !va || !vb || !C || !zin || !vin || !idx || !wr || !last ||
        !done_flag || !ws || !nb) {
        st = ema_fail(err, EMA_ENOMEM, "LSCE: out of memory");
        goto done;
    }
    /* The mode-vector fit reads y_v (reference q) at column v*m+q with stride L: Y's layout. */
    if ((st = ema_diag_begin(&bld, "lsce", set, &cfg, k0, N, nv, err)))
        goto done;
    bld.d->order_max = 0;
    size_t n_prev = 0;
    for (size_t p = (size_t)cfg.order_min; p <= pmax; p += (size_t)cfg.order_step) {
        size_t P = p * m;
        if (P > rank)
            break;
        double tp = now_s(), cp = cpu_now_s();
        /* Coefficients: R[0:P, 0:P] C = (Q^H b)[0:P], b = the last m columns. */
        for (size_t q = 0; q < m; q++)
            for (size_t r = 0; r < P; r++)
                C[r + q * P] = A[r + (pmax * m + q) * rows];
        info = LAPACKE_ztrtrs(LAPACK_COL_MAJOR, 'U', 'N', 'N', (lapack_int)P, (lapack_int)m, A,
                              (lapack_int)rows, C, (lapack_int)P);
        if (info != 0)
            break;
        /* y_s^T = sum_j y_{s+j}^T C_j: in reversed time u_r = y_{-r} the forward recursion
         * u_r^T = sum_j u_{r-j}^T C_j, whose block companion matrix (first block row C_j^T)
         * has the eigenvalues w = 1/z of the modes z^s: the roots of the matrix polynomial
         * w^p I - sum_j C_j^T w^(p-j). They are found by the Ehrlich-Aberth iteration started
         * from the previous order's roots (O(n^2) per sweep, against O(n^3) for the QR
         * algorithm on the companion matrix); the eigenvalues of the companion matrix are
         * taken at the first order and whenever the iteration does not converge. */
        int have = 0;
        if (!companion_only && n_prev > 0 && n_prev < P) {
            double lr = 0;
            for (size_t r = 0; r < n_prev; r++)
                lr += log(cabs(wr[r]));
            double rad = exp(lr / (double)n_prev);
            for (size_t r = n_prev; r < P; r++)
                wr[r] = rad * cexp(I * (TWO_PI * ((double)(r - n_prev) + 0.5) /
                                            (double)(P - n_prev) + 0.4));
            for (size_t j = 0; j < p; j++) /* the blocks -C_j^T, contiguous */
                for (size_t b = 0; b < m; b++)
                    for (size_t a = 0; a < m; a++)
                        nb[j * m * m + a + b * m] = -C[(j * m + a) + b * P];
            have = aberth_roots(wr, P, nb, p, m, done_flag, last, ws) == 0;
        }
        if (have) {
            tmr.n_aberth++;
        } else {
            memset(comp, 0, P * P * sizeof *comp);
            for (size_t j = 0; j < p; j++)
                for (size_t a = 0; a < m; a++)
                    for (size_t b = 0; b < m; b++)
                        comp[a + (j * m + b) * P] = C[(j * m + a) + b * P];
            for (size_t r = m; r < P; r++)
                comp[r + (r - m) * P] = 1;
            info = LAPACKE_zgeev(LAPACK_COL_MAJOR, 'N', 'N', (lapack_int)P, comp, (lapack_int)P,
                                 wr, NULL, 1, NULL, 1);
            if (info < 0) {
                st = ema_fail(err, EMA_EINTERNAL, "LSCE: eigenvalues failed (info %d)", (int)info);
                goto done;
            }
            if (info > 0) { /* no convergence: this order is left out */
                n_prev = 0;
                continue;
            }
        }
        n_prev = P;
        for (size_t r = 0; r < P; r++) {
            if (!(cabs(wr[r]) > 0)) { /* w = 0: a pole at infinity */
                z[r] = lam[r] = NAN;
                continue;
            }
            double complex zr = 1.0 / wr[r];
            double ang = carg(zr);
            if (ang < 0)
                ang += TWO_PI;
            z[r] = zr;
            lam[r] = log(cabs(zr)) / dt + I * (ang / dt + w_lo);
            /* A pole whose half-power band (f_d -+ -Re(lambda) / 2 pi) reaches beyond the
             * band's edge stands for a resonance the band cuts: its estimate is made by the
             * truncation there (a mode just outside the band appears just inside it), so it
             * is not a physical pole of the band. */
            double fd = cimag(lam[r]) / TWO_PI, hw = -creal(lam[r]) / TWO_PI;
            if (hw > 0 && (fd - hw < band_lo || fd + hw > band_hi))
                z[r] = lam[r] = NAN;
        }
        double tv = now_s(), cv = cpu_now_s();
        tmr.poles_s += tv - tp, tmr.poles_cpu_s += cv - cp;
        {
            /* Least-squares amplitudes over the (virtual) FRFs, for the poles inside the band
             * only (the others would leave fewer samples than unknowns at high orders). */
            size_t np = 0;
            for (size_t r = 0; r < P; r++) {
                double fd = cimag(lam[r]) / TWO_PI;
                if (creal(lam[r]) < 0 && fd >= band_lo && fd <= band_hi && isfinite(fd))
                    zin[np] = z[r], idx[np++] = r;
            }
            mode_vectors(zin, np, Y, L, nv, va, vb, vin, vwork, vlwork);
            memset(vec, 0, P * nv * sizeof *vec);
            for (size_t r = 0; r < np; r++)
                memcpy(vec + idx[r] * nv, vin + r * nv, nv * sizeof *vec);
        }
        tmr.vectors_s += now_s() - tv, tmr.vectors_cpu_s += cpu_now_s() - cv;
        if ((st = ema_diag_push_order(&bld, set, &cfg, (int)p, lam, vec, P, err)))
            goto done;
        tmr.n_orders++;
    }
    if (bld.d->order_max == 0)
        bld.d->order_max = cfg.order_min;
    t0 = now_s(), c0 = cpu_now_s();
    st = ema_diag_end(&bld, &cfg, out, err);
    tmr.classify_s = now_s() - t0, tmr.classify_cpu_s = cpu_now_s() - c0;
    if (tm)
        *tm = tmr;

done:
    if (bld.d)
        ema_stab_diagram_free(bld.d);
    if (ir)
        fftw_free(ir);
    free(G), free(U), free(Y), free(A), free(tau), free(sv), free(superb);
    free(comp), free(z), free(lam), free(vec), free(va), free(vb);
    free(C), free(zin), free(vin), free(idx), free(wr), free(last), free(done_flag), free(ws), free(nb), free(vwork);
    free(g.resp_of), free(g.ref_of);
    return st;
}

ema_status ema_lsce_poles_timed(const ema_frf_set *set, const ema_modal_config *cfg,
                                ema_stab_diagram **out, ema_lsce_timing *tm, ema_error *err)
{
    return lsce_poles(set, cfg, out, tm, 0, err);
}

ema_status ema_lsce_poles_companion(const ema_frf_set *set, const ema_modal_config *cfg,
                                    ema_stab_diagram **out, ema_error *err)
{
    return lsce_poles(set, cfg, out, NULL, 1, err);
}

ema_status ema_lsce_poles(const ema_frf_set *set, const ema_modal_config *cfg,
                          ema_stab_diagram **out, ema_error *err)
{
    return lsce_poles(set, cfg, out, NULL, 0, err);
}
