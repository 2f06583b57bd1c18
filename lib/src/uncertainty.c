/* Uncertainty of identified poles from the identification itself: the spread of the poles over
 * the model orders, the step to the least-squares optimum of the FRFs, the linearised misfit
 * and the agreement of the FRFs with each other (docs/modal.md, "Uncertainty per mode"). */
#include <complex.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ema/identify.h"
#include "identify_private.h"
#include "internal.h"
#include "modal_private.h"

#define TWO_PI 6.283185307179586476925286766559

static double complex ipow(double complex x, int q)
{
    double complex r = 1;
    for (int k = 0; k < q; k++)
        r *= x;
    return r;
}

/* Sample standard deviations of frequency and damping of the poles of d that stand for the
 * data pole lam: per order of the upper half of the orders (the automatic selection counts
 * those; low orders that have not resolved a mode yet would dominate the spread), the nearest
 * pole of class freq+damp or better within tol |lam|. NaN with fewer than three orders. */
static void order_spread(const ema_stab_diagram *d, double complex lam, double tol,
                         double *sf_hz, double *sz)
{
    *sf_hz = NAN;
    *sz = NAN;
    if (!d || d->n_poles == 0)
        return;
    double s1 = 0, s2 = 0, z1 = 0, z2 = 0;
    size_t cnt = 0;
    size_t i = 0;
    while (i < d->n_poles) {
        int o = d->poles[i].order;
        if (2 * o < d->order_min + d->order_max) { /* the lower half of the orders */
            i++;
            continue;
        }
        double bd = INFINITY;
        const ema_pole *best = NULL;
        for (; i < d->n_poles && d->poles[i].order == o; i++) {
            const ema_pole *p = &d->poles[i];
            if (p->cls < EMA_POLE_FREQ_DAMP)
                continue;
            double dd = cabs(p->lambda - lam);
            if (dd <= tol * cabs(lam) && dd < bd)
                bd = dd, best = p;
        }
        if (best) {
            s1 += best->frequency_hz;
            s2 += best->frequency_hz * best->frequency_hz;
            z1 += best->damping_ratio;
            z2 += best->damping_ratio * best->damping_ratio;
            cnt++;
        }
    }
    if (cnt < 3)
        return;
    double c = (double)cnt;
    *sf_hz = sqrt(fmax(0, (s2 - s1 * s1 / c) / (c - 1)));
    *sz = sqrt(fmax(0, (z2 - z1 * z1 / c) / (c - 1)));
}

/* Gradients of f = |l| / 2 pi and zeta = -Re l / |l| with respect to (Re l, Im l). */
static void gradients(double complex l, double gf[2], double gz[2])
{
    double a = creal(l), b = cimag(l), m = cabs(l);
    gf[0] = a / (m * TWO_PI);
    gf[1] = b / (m * TWO_PI);
    gz[0] = -1 / m + a * a / (m * m * m);
    gz[1] = a * b / (m * m * m);
}

static double quad2(const double g[2], const double *c, size_t ld)
{
    return g[0] * g[0] * c[0] + 2 * g[0] * g[1] * c[ld] + g[1] * g[1] * c[ld + 1];
}

/* Solve the symmetric 2x2 system a x = b; returns 0 if singular. */
static int solve2(const double a[4], const double b[2], double x[2], double inv[4])
{
    double det = a[0] * a[3] - a[1] * a[2];
    if (!(fabs(det) > 1e-300) || !isfinite(det))
        return 0;
    inv[0] = a[3] / det;
    inv[1] = -a[1] / det;
    inv[2] = -a[2] / det;
    inv[3] = a[0] / det;
    x[0] = inv[0] * b[0] + inv[2] * b[1];
    x[1] = inv[1] * b[0] + inv[3] * b[1];
    return 1;
}

ema_status ema_pole_uncertainty(const ema_frf_set *set, const ema_lsfd_result *fit,
                                const ema_stab_diagram *d, int residuals,
                                ema_pole_uncertainty_result *out, ema_error *err)
{
    const size_t n = fit->n_modes, nf = set->n_frf, nl = set->n_freq;
    if (fit->n_frf != nf)
        return ema_fail(err, EMA_EDIM, "uncertainty: LSFD result of %zu FRFs for %zu", fit->n_frf,
                        nf);
    for (size_t j = 0; j < n; j++) {
        ema_pole_uncertainty_result *o = &out[j];
        o->frequency_hz = o->damping = NAN;
        o->order_spread_hz = o->order_spread_damping = NAN;
        o->step_hz = o->step_damping = NAN;
        o->misfit_hz = o->misfit_damping = NAN;
        o->consistency = NAN;
        o->n_frf_seen = 0;
    }
    if (n == 0)
        return EMA_OK;
    size_t k0, N;
    ema_status st = ema_modal_band_lines(set, fit->band_hz, 8, &k0, &N, err);
    if (st)
        return st;
    const size_t rows = 2 * N, ncol = 2 * n + (residuals ? 2 : 0), P = 2 * n;
    if (rows <= ncol + P)
        return ema_fail(err, EMA_EINVAL, "uncertainty: %zu lines for %zu poles", N, n);
    const int q = ema_modal_q(set->type);
    double *A = ema_calloc(rows * ncol, sizeof *A), *tau = ema_calloc(ncol, sizeof *tau);
    double *D = ema_calloc(rows * P, sizeof *D), *r = ema_calloc(rows, sizeof *r);
    double *G = ema_calloc(P * P, sizeof *G), *g = ema_calloc(P, sizeof *g);
    double *Wj = ema_calloc(4 * n, sizeof *Wj), *Wd = ema_calloc(2 * n, sizeof *Wd);
    double *dj = ema_calloc(2 * n * nf, sizeof *dj), *Cj = ema_calloc(4 * n * nf, sizeof *Cj);
    double complex *iw = ema_calloc(N, sizeof *iw);
    if (!A || !tau || !D || !r || !G || !g || !Wj || !Wd || !dj || !Cj || !iw) {
        st = ema_fail(err, EMA_ENOMEM, "uncertainty: out of memory");
        goto done;
    }
    /* The LSFD basis for the fixed poles, and its QR: projections onto the complement of the
     * linear parameters (residues, residuals) give the variable-projection Jacobian. */
    for (size_t k = 0; k < N; k++) {
        iw[k] = I * TWO_PI * ema_frf_set_freq(set, k0 + k);
        double complex gq = ipow(iw[k], q);
        for (size_t j = 0; j < n; j++) {
            double complex a = 1.0 / (iw[k] - fit->lambda[j]);
            double complex b = 1.0 / (iw[k] - conj(fit->lambda[j]));
            double complex c1 = gq * (a + b), c2 = gq * I * (a - b);
            A[k + 2 * j * rows] = creal(c1);
            A[N + k + 2 * j * rows] = cimag(c1);
            A[k + (2 * j + 1) * rows] = creal(c2);
            A[N + k + (2 * j + 1) * rows] = cimag(c2);
        }
        if (residuals) {
            double complex cl = gq / (iw[k] * iw[k]);
            A[k + 2 * n * rows] = creal(cl);
            A[N + k + 2 * n * rows] = cimag(cl);
            A[k + (2 * n + 1) * rows] = creal(gq);
            A[N + k + (2 * n + 1) * rows] = cimag(gq);
        }
    }
    for (size_t c = 0; c < ncol; c++) {
        double s = 0;
        for (size_t k = 0; k < rows; k++)
            s += A[k + c * rows] * A[k + c * rows];
        s = s > 0 ? 1 / sqrt(s) : 1;
        for (size_t k = 0; k < rows; k++)
            A[k + c * rows] *= s;
    }
    lapack_int info = LAPACKE_dgeqrf(LAPACK_COL_MAJOR, (lapack_int)rows, (lapack_int)ncol, A,
                                     (lapack_int)rows, tau);
    if (info) {
        st = ema_fail(err, EMA_EINTERNAL, "uncertainty: dgeqrf %d", (int)info);
        goto done;
    }
    /* The derivatives of the model by the poles (residues fixed): for pole j with residue
     * R = x + i y in an FRF, d/dRe(lambda) = x S_j + y T_j and d/dIm(lambda) = x T_j - y S_j,
     * where S_j = (i w)^q (a^2 + b^2) and T_j = i (i w)^q (a^2 - b^2), a = 1/(i w - lambda),
     * b = 1/(i w - conj lambda) (real and imaginary parts stacked), are the same for every FRF.
     * Their projection onto the complement of the linear parameters, B = (I - Q Q^T) [S T], and
     * its Gram matrix M = B^T B are computed once; per FRF the projected derivatives are D = B E
     * (E block diagonal, 2 x 2 per pole, from the residues), so D^T D = E^T M E, D^T r = E^T B^T r:
     * the same sums as projecting every FRF's derivatives, without a projection per FRF. */
    double complex *ab = ema_calloc(2 * N * n, sizeof *ab);
    double *M = ema_calloc(P * P, sizeof *M), *cr = ema_calloc(P, sizeof *cr);
    if (!ab || !M || !cr) {
        free(ab), free(M), free(cr);
        st = ema_fail(err, EMA_ENOMEM, "uncertainty: out of memory");
        goto done;
    }
    for (size_t k = 0; k < N; k++) {
        double complex gq = ipow(iw[k], q);
        for (size_t j = 0; j < n; j++) {
            double complex l = fit->lambda[j];
            double complex a = 1.0 / (iw[k] - l), b = 1.0 / (iw[k] - conj(l));
            ab[2 * (k + j * N)] = a;
            ab[2 * (k + j * N) + 1] = b;
            double complex s = gq * (a * a + b * b), t = gq * I * (a * a - b * b);
            D[k + 2 * j * rows] = creal(s);
            D[N + k + 2 * j * rows] = cimag(s);
            D[k + (2 * j + 1) * rows] = creal(t);
            D[N + k + (2 * j + 1) * rows] = cimag(t);
        }
    }
    info = LAPACKE_dormqr(LAPACK_COL_MAJOR, 'L', 'T', (lapack_int)rows, (lapack_int)P,
                          (lapack_int)ncol, A, (lapack_int)rows, tau, D, (lapack_int)rows);
    if (info == 0) {
        for (size_t c = 0; c < P; c++)
            memset(D + c * rows, 0, ncol * sizeof *D);
        info = LAPACKE_dormqr(LAPACK_COL_MAJOR, 'L', 'N', (lapack_int)rows, (lapack_int)P,
                              (lapack_int)ncol, A, (lapack_int)rows, tau, D, (lapack_int)rows);
    }
    if (info) {
        free(ab), free(M), free(cr);
        st = ema_fail(err, EMA_EINTERNAL, "uncertainty: dormqr %d", (int)info);
        goto done;
    }
    for (size_t a = 0; a < P; a++)
        for (size_t b = 0; b <= a; b++) {
            double u = 0;
            for (size_t k = 0; k < rows; k++)
                u += D[k + a * rows] * D[k + b * rows];
            M[a + b * P] = M[b + a * P] = u;
        }
    double ss_all = 0;
    for (size_t i = 0; i < nf; i++) {
        const double complex *h = set->h + k0 + i * nl;
        /* Residual of the fit. */
        for (size_t k = 0; k < N; k++) {
            double complex gq = ipow(iw[k], q), m = fit->lower[i] / (iw[k] * iw[k]) +
                                                    fit->upper[i];
            for (size_t j = 0; j < n; j++) {
                double complex R = fit->residue[i + j * nf];
                m += R * ab[2 * (k + j * N)] + conj(R) * ab[2 * (k + j * N) + 1];
            }
            double complex e = h[k] - gq * m;
            r[k] = creal(e);
            r[N + k] = cimag(e);
        }
        double ss = 0;
        for (size_t k = 0; k < rows; k++)
            ss += r[k] * r[k];
        ss_all += ss;
        double s2_i = ss / (double)(rows - ncol);
        for (size_t a = 0; a < P; a++) {
            double t = 0;
            for (size_t k = 0; k < rows; k++)
                t += D[k + a * rows] * r[k];
            cr[a] = t;
        }
        /* E_j = [[x, -y], [y, x]]: the columns d/dRe, d/dIm of pole j in the basis S_j, T_j */
        for (size_t j = 0; j < n; j++) {
            double complex Rj = fit->residue[i + j * nf];
            const double ej[4] = {creal(Rj), cimag(Rj), -cimag(Rj), creal(Rj)};
            g[2 * j] += ej[0] * cr[2 * j] + ej[1] * cr[2 * j + 1];
            g[2 * j + 1] += ej[2] * cr[2 * j] + ej[3] * cr[2 * j + 1];
            for (size_t kk = 0; kk <= j; kk++) {
                double complex Rk = fit->residue[i + kk * nf];
                const double ek[4] = {creal(Rk), cimag(Rk), -cimag(Rk), creal(Rk)};
                const double *mb = M + 2 * j + 2 * kk * P; /* M's block (j, kk) */
                const double m00 = mb[0], m10 = mb[1], m01 = mb[P], m11 = mb[P + 1];
                for (int s = 0; s < 2; s++) {
                    /* u = E_j[:, s]^T M_jk */
                    double u0 = ej[2 * s] * m00 + ej[2 * s + 1] * m10;
                    double u1 = ej[2 * s] * m01 + ej[2 * s + 1] * m11;
                    for (int t = 0; t < 2; t++) {
                        double v = u0 * ek[2 * t] + u1 * ek[2 * t + 1];
                        size_t ra = 2 * j + (size_t)s, cb = 2 * kk + (size_t)t;
                        G[ra + cb * P] += v;
                        if (kk != j)
                            G[cb + ra * P] += v;
                    }
                }
            }
        }
        /* This FRF alone, each pole alone: its step and the step's noise covariance. */
        for (size_t j = 0; j < n; j++) {
            double complex Rj = fit->residue[i + j * nf];
            const double x0 = creal(Rj), y0 = cimag(Rj);
            const double *mb = M + 2 * j + 2 * j * P;
            const double m00 = mb[0], m10 = mb[1], m11 = mb[P + 1];
            /* Da = x S + y T, Db = -y S + x T (projected) */
            double a2[4], b2[2], x[2], inv[4];
            a2[0] = x0 * x0 * m00 + 2 * x0 * y0 * m10 + y0 * y0 * m11;
            a2[1] = -x0 * y0 * m00 + (x0 * x0 - y0 * y0) * m10 + x0 * y0 * m11;
            a2[3] = y0 * y0 * m00 - 2 * x0 * y0 * m10 + x0 * x0 * m11;
            a2[2] = a2[1];
            b2[0] = x0 * cr[2 * j] + y0 * cr[2 * j + 1];
            b2[1] = -y0 * cr[2 * j] + x0 * cr[2 * j + 1];
            double *xi = dj + 2 * (j + i * n), *ci = Cj + 4 * (j + i * n);
            if (!(s2_i > 0) || !solve2(a2, b2, x, inv)) {
                ci[0] = ci[1] = ci[2] = ci[3] = NAN;
                continue;
            }
            xi[0] = x[0], xi[1] = x[1];
            for (int t = 0; t < 4; t++)
                ci[t] = s2_i * inv[t];
            /* weights W = C^-1 = a2 / s2 */
            for (int t = 0; t < 4; t++)
                Wj[4 * j + t] += a2[t] / s2_i;
            Wd[2 * j] += (a2[0] * x[0] + a2[1] * x[1]) / s2_i;
            Wd[2 * j + 1] += (a2[2] * x[0] + a2[3] * x[1]) / s2_i;
        }
    }
    free(ab), free(M), free(cr);
    /* Joint step to the least-squares optimum and its linearised covariance. */
    {
        const size_t dofs = nf * (rows - ncol) - P;
        double s2 = dofs > 0 ? ss_all / (double)dofs : NAN;
        double *Ginv = ema_calloc(P * P, sizeof *Ginv), *step = ema_calloc(P, sizeof *step);
        lapack_int *ipiv = ema_calloc(P, sizeof *ipiv);
        if (!Ginv || !step || !ipiv) {
            free(Ginv), free(step), free(ipiv);
            st = ema_fail(err, EMA_ENOMEM, "uncertainty: out of memory");
            goto done;
        }
        memcpy(Ginv, G, P * P * sizeof *G);
        /* Jacobi scaling keeps the inversion well conditioned. */
        double *sc = step;
        for (size_t a = 0; a < P; a++)
            sc[a] = G[a + a * P] > 0 ? 1 / sqrt(G[a + a * P]) : 1;
        for (size_t a = 0; a < P; a++)
            for (size_t b = 0; b < P; b++)
                Ginv[a + b * P] *= sc[a] * sc[b];
        int ok = LAPACKE_dgetrf(LAPACK_COL_MAJOR, (lapack_int)P, (lapack_int)P, Ginv,
                                (lapack_int)P, ipiv) == 0 &&
                 LAPACKE_dgetri(LAPACK_COL_MAJOR, (lapack_int)P, Ginv, (lapack_int)P, ipiv) == 0;
        if (ok) {
            for (size_t a = 0; a < P; a++)
                for (size_t b = 0; b < P; b++)
                    Ginv[a + b * P] *= sc[a] * sc[b];
            for (size_t a = 0; a < P; a++) {
                double t = 0;
                for (size_t b = 0; b < P; b++)
                    t += Ginv[a + b * P] * g[b];
                step[a] = t;
            }
        }
        for (size_t j = 0; j < n && ok; j++) {
            ema_pole_uncertainty_result *o = &out[j];
            double complex l = ema_modal_unwindow(fit->lambda[j], set->exp_window_tau_s);
            double gf[2], gz[2];
            gradients(l, gf, gz);
            const double *cj = Ginv + 2 * j + 2 * j * P;
            o->step_hz = fabs(gf[0] * step[2 * j] + gf[1] * step[2 * j + 1]);
            o->step_damping = fabs(gz[0] * step[2 * j] + gz[1] * step[2 * j + 1]);
            o->misfit_hz = sqrt(fmax(0, s2 * quad2(gf, cj, P)));
            o->misfit_damping = sqrt(fmax(0, s2 * quad2(gz, cj, P)));
        }
        free(Ginv), free(step), free(ipiv);
    }
    /* Agreement of the FRFs: chi^2 of the single-FRF steps about their weighted mean. */
    for (size_t j = 0; j < n; j++) {
        double x[2], inv[4];
        ema_pole_uncertainty_result *o = &out[j];
        if (!solve2(Wj + 4 * j, Wd + 2 * j, x, inv))
            continue;
        double c2 = 0, wmax = 0;
        size_t seen = 0;
        for (size_t i = 0; i < nf; i++) {
            const double *ci = Cj + 4 * (j + i * n);
            if (isfinite(ci[0]))
                wmax = fmax(wmax, 1 / ci[0]);
        }
        for (size_t i = 0; i < nf; i++) {
            const double *xi = dj + 2 * (j + i * n), *ci = Cj + 4 * (j + i * n);
            double w[4], e[2] = {xi[0] - x[0], xi[1] - x[1]}, dummy[2];
            if (!isfinite(ci[0]) || !solve2(ci, e, dummy, w))
                continue;
            /* FRFs with less than 1e-4 of the best one's information hardly see the pole */
            if (w[0] < 1e-4 * wmax)
                continue;
            c2 += e[0] * (w[0] * e[0] + w[2] * e[1]) + e[1] * (w[1] * e[0] + w[3] * e[1]);
            seen++;
        }
        o->n_frf_seen = seen;
        o->consistency = seen > 1 ? sqrt(c2 / (2.0 * (double)(seen - 1))) : NAN;
    }
    for (size_t j = 0; j < n; j++) {
        ema_pole_uncertainty_result *o = &out[j];
        order_spread(d, fit->lambda[j], 0.002, &o->order_spread_hz, &o->order_spread_damping);
        double b = isfinite(o->consistency) && o->consistency > 1 ? o->consistency : 1;
        double sf = 0, sz = 0;
        if (isfinite(o->order_spread_hz))
            sf += o->order_spread_hz * o->order_spread_hz,
                sz += o->order_spread_damping * o->order_spread_damping;
        if (isfinite(o->step_hz))
            sf += o->step_hz * o->step_hz, sz += o->step_damping * o->step_damping;
        if (isfinite(o->misfit_hz))
            sf += b * b * o->misfit_hz * o->misfit_hz,
                sz += b * b * o->misfit_damping * o->misfit_damping;
        o->frequency_hz = sqrt(sf);
        o->damping = sqrt(sz);
    }
done:
    free(A), free(tau), free(D), free(r), free(G), free(g), free(Wj), free(Wd);
    free(dj), free(Cj), free(iw);
    return st;
}

ema_status ema_identify_fit_poles(const ema_frf_set *set, const double *band_hz,
                                  double complex *lam, size_t *n, int residuals,
                                  const ema_stab_diagram *d, ema_lsfd_result **fit,
                                  ema_pole_uncertainty_result **unc, size_t *merged,
                                  ema_error *err)
{
    *fit = NULL;
    *unc = NULL;
    *merged = 0;
    for (;;) {
        ema_status st = ema_lsfd_fit(set, band_hz, lam, *n, residuals, fit, err);
        if (st)
            return st;
        ema_pole_uncertainty_result *u = ema_calloc(*n ? *n : 1, sizeof *u);
        if (!u) {
            ema_lsfd_result_free(*fit);
            *fit = NULL;
            return ema_fail(err, EMA_ENOMEM, "out of memory");
        }
        if ((st = ema_pole_uncertainty(set, *fit, d, residuals, u, err))) {
            free(u);
            ema_lsfd_result_free(*fit);
            *fit = NULL;
            return st;
        }
        /* the closest pair of neighbours that the data cannot tell apart */
        size_t best = SIZE_MAX;
        double bd = INFINITY;
        for (size_t r = 0; r + 1 < *n; r++) {
            double complex a = ema_modal_unwindow(lam[r], set->exp_window_tau_s);
            double complex b = ema_modal_unwindow(lam[r + 1], set->exp_window_tau_s);
            double fa = cabs(a) / TWO_PI, fb = cabs(b) / TWO_PI, dist = fabs(fb - fa);
            double hb = fmin(-creal(a), -creal(b)) / TWO_PI; /* zeta f, Hz */
            double sg = fmin(isfinite(u[r].frequency_hz) ? u[r].frequency_hz : INFINITY,
                             isfinite(u[r + 1].frequency_hz) ? u[r + 1].frequency_hz : INFINITY);
            if (dist < hb && dist < sg && dist < bd)
                bd = dist, best = r;
        }
        if (best == SIZE_MAX) {
            *unc = u;
            return EMA_OK;
        }
        free(u);
        ema_lsfd_result_free(*fit);
        *fit = NULL;
        lam[best] = 0.5 * (lam[best] + lam[best + 1]);
        memmove(lam + best + 1, lam + best + 2, (*n - best - 2) * sizeof *lam);
        (*n)--;
        (*merged)++;
    }
}
