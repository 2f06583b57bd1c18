/* Least-squares frequency-domain (LSFD) residues for fixed poles, with lower and upper
 * residuals, and the mode set (scaled shapes, MPC, MPD) built from them. See docs/modal.md. */
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ema/modal.h"
#include "internal.h"
#include "modal_private.h"

#define TWO_PI 6.283185307179586

void ema_lsfd_result_free(ema_lsfd_result *r)
{
    if (!r)
        return;
    free(r->lambda);
    free(r->residue);
    free(r->lower);
    free(r->upper);
    free(r);
}

static double complex ipow(double complex iw, int q)
{
    double complex r = 1;
    for (int k = 0; k < q; k++)
        r *= iw;
    return r;
}

ema_status ema_lsfd_fit(const ema_frf_set *set, const double *band_hz,
                        const double complex *lambda, size_t n, int residuals,
                        ema_lsfd_result **out, ema_error *err)
{
    *out = NULL;
    if (n == 0)
        return ema_fail(err, EMA_EINVAL, "LSFD: no pole to fit");
    for (size_t r = 0; r < n; r++)
        if (!(cimag(lambda[r]) > 0) || !isfinite(creal(lambda[r])))
            return ema_fail(err, EMA_EINVAL, "LSFD: pole %zu = %g%+gi rad/s: expected Im > 0",
                            r + 1, creal(lambda[r]), cimag(lambda[r]));
    size_t ncol = 2 * n + (residuals ? 2 : 0);
    size_t k0, N;
    ema_status st = ema_modal_band_lines(set, band_hz, ncol / 2 + 2, &k0, &N, err);
    if (st)
        return st;
    const size_t nf = set->n_frf, rows = 2 * N;
    const int q = ema_modal_q(set->type);
    double *A = ema_calloc(rows * ncol, sizeof *A);
    double *B = ema_calloc(rows * nf, sizeof *B);
    double *scale = ema_calloc(ncol, sizeof *scale);
    ema_lsfd_result *res = ema_calloc(1, sizeof *res);
    if (res) {
        res->lambda = ema_calloc(n, sizeof *res->lambda);
        res->residue = ema_calloc(n * nf, sizeof *res->residue);
        res->lower = ema_calloc(nf, sizeof *res->lower);
        res->upper = ema_calloc(nf, sizeof *res->upper);
    }
    if (!A || !B || !scale || !res || !res->lambda || !res->residue || !res->lower ||
        !res->upper) {
        st = ema_fail(err, EMA_ENOMEM, "LSFD: out of memory");
        goto done;
    }
    for (size_t k = 0; k < N; k++) {
        double w = TWO_PI * ema_frf_set_freq(set, k0 + k);
        double complex iw = I * w, g = ipow(iw, q);
        for (size_t r = 0; r < n; r++) {
            double complex a = 1.0 / (iw - lambda[r]), b = 1.0 / (iw - conj(lambda[r]));
            double complex c1 = g * (a + b), c2 = g * I * (a - b);
            A[k + (2 * r) * rows] = creal(c1);
            A[N + k + (2 * r) * rows] = cimag(c1);
            A[k + (2 * r + 1) * rows] = creal(c2);
            A[N + k + (2 * r + 1) * rows] = cimag(c2);
        }
        if (residuals) {
            double complex cl = g / (iw * iw), cu = g;
            A[k + (2 * n) * rows] = creal(cl);
            A[N + k + (2 * n) * rows] = cimag(cl);
            A[k + (2 * n + 1) * rows] = creal(cu);
            A[N + k + (2 * n + 1) * rows] = cimag(cu);
        }
        for (size_t i = 0; i < nf; i++) {
            double complex h = set->h[k0 + k + i * set->n_freq];
            B[k + i * rows] = creal(h);
            B[N + k + i * rows] = cimag(h);
        }
    }
    for (size_t c = 0; c < ncol; c++) {
        double s = 0;
        for (size_t k = 0; k < rows; k++)
            s += A[k + c * rows] * A[k + c * rows];
        s = sqrt(s);
        scale[c] = s > 0 ? s : 1;
        for (size_t k = 0; k < rows; k++)
            A[k + c * rows] /= scale[c];
    }
    lapack_int info = LAPACKE_dgels(LAPACK_COL_MAJOR, 'N', (lapack_int)rows, (lapack_int)ncol,
                                    (lapack_int)nf, A, (lapack_int)rows, B, (lapack_int)rows);
    if (info != 0) {
        st = info < 0 ? ema_fail(err, EMA_EINTERNAL, "LSFD: dgels argument %d", (int)-info)
                      : ema_fail(err, EMA_ESINGULAR,
                                 "LSFD: the %zu poles give a rank-deficient fit (two poles "
                                 "coincide?)", n);
        goto done;
    }
    res->n_modes = n;
    res->n_frf = nf;
    res->band_hz[0] = ema_frf_set_freq(set, k0);
    res->band_hz[1] = ema_frf_set_freq(set, k0 + N - 1);
    memcpy(res->lambda, lambda, n * sizeof *lambda);
    for (size_t i = 0; i < nf; i++) {
        const double *x = B + i * rows;
        for (size_t r = 0; r < n; r++)
            res->residue[i + r * nf] = x[2 * r] / scale[2 * r] + I * x[2 * r + 1] / scale[2 * r + 1];
        if (residuals) {
            res->lower[i] = x[2 * n] / scale[2 * n];
            res->upper[i] = x[2 * n + 1] / scale[2 * n + 1];
        }
    }
    *out = res;
    res = NULL;
done:
    free(A), free(B), free(scale);
    ema_lsfd_result_free(res);
    return st;
}

/* Index of the mode order by frequency. */
typedef struct {
    double f;
    size_t r;
} fidx;

static int cmp_fidx(const void *a, const void *b)
{
    const fidx *x = a, *y = b;
    return (x->f > y->f) - (x->f < y->f);
}

ema_status ema_modal_modes(const ema_frf_set *set, const ema_lsfd_result *fit, const char *method,
                           ema_mode_set **out, ema_error *err)
{
    *out = NULL;
    const size_t nf = set->n_frf;
    if (fit->n_frf != nf)
        return ema_fail(err, EMA_EDIM, "LSFD result of %zu FRFs for a set of %zu", fit->n_frf, nf);
    /* Distinct references and responses. */
    size_t n_ref = 0, n_resp = 0;
    for (size_t i = 0; i < nf; i++) {
        size_t j;
        for (j = 0; j < i; j++)
            if (set->ref_node[j] == set->ref_node[i] && set->ref_dir[j] == set->ref_dir[i])
                break;
        n_ref += j == i;
        for (j = 0; j < i; j++)
            if (set->resp_node[j] == set->resp_node[i] && set->resp_dir[j] == set->resp_dir[i])
                break;
        n_resp += j == i;
    }
    int by_ref = n_ref > n_resp; /* roving hammer: DOFs are the references */
    /* The reference (or, by reciprocity, the response) the shape is read along: with a driving
     * point first, else the one with the most FRFs. */
    int fix_node = 0, fix_dir = 0;
    size_t best_count = 0;
    int best_dp = 0;
    for (size_t i = 0; i < nf; i++) {
        int fn = by_ref ? set->resp_node[i] : set->ref_node[i];
        int fd = by_ref ? set->resp_dir[i] : set->ref_dir[i];
        size_t count = 0;
        int dp = 0;
        for (size_t j = 0; j < nf; j++) {
            int gn = by_ref ? set->resp_node[j] : set->ref_node[j];
            int gd = by_ref ? set->resp_dir[j] : set->ref_dir[j];
            if (gn == fn && gd == fd) {
                count++;
                if (set->resp_node[j] == set->ref_node[j] && set->resp_dir[j] == set->ref_dir[j])
                    dp = 1;
            }
        }
        if (i == 0 || dp > best_dp || (dp == best_dp && count > best_count))
            fix_node = fn, fix_dir = fd, best_count = count, best_dp = dp;
    }
    size_t *frf_of = ema_calloc(nf, sizeof *frf_of);
    unsigned char *flip = ema_calloc(nf, 1); /* DOF j is on the other side of FRF frf_of[j] */
    fidx *ord = ema_calloc(fit->n_modes ? fit->n_modes : 1, sizeof *ord);
    if (!frf_of || !ord || !flip) {
        free(frf_of), free(ord), free(flip);
        return ema_fail(err, EMA_ENOMEM, "mode set: out of memory");
    }
    size_t n_dof = 0, dp_frf = SIZE_MAX;
    for (size_t i = 0; i < nf; i++) {
        int fn = by_ref ? set->resp_node[i] : set->ref_node[i];
        int fd = by_ref ? set->resp_dir[i] : set->ref_dir[i];
        if (fn != fix_node || fd != fix_dir)
            continue;
        int dn = by_ref ? set->ref_node[i] : set->resp_node[i];
        int dd = by_ref ? set->ref_dir[i] : set->resp_dir[i];
        size_t j;
        for (j = 0; j < n_dof; j++) {
            size_t f = frf_of[j];
            int en = by_ref ? set->ref_node[f] : set->resp_node[f];
            int ed = by_ref ? set->ref_dir[f] : set->resp_dir[f];
            if (en == dn && ed == dd)
                break;
        }
        if (j < n_dof)
            continue;
        frf_of[n_dof++] = i;
        if (set->resp_node[i] == set->ref_node[i] && set->resp_dir[i] == set->ref_dir[i])
            dp_frf = n_dof - 1;
    }
    /* DOFs of the other side (the fixed sensors of a roving-hammer grid, the other references
     * of a shaker grid) through the FRFs that have the fixed DOF on that side: their residues
     * are phi_k phi_fix as well. */
    for (size_t i = 0; i < nf; i++) {
        int fn = by_ref ? set->ref_node[i] : set->resp_node[i];
        int fd = by_ref ? set->ref_dir[i] : set->resp_dir[i];
        if (fn != fix_node || fd != fix_dir)
            continue;
        int dn = by_ref ? set->resp_node[i] : set->ref_node[i];
        int dd = by_ref ? set->resp_dir[i] : set->ref_dir[i];
        size_t j;
        for (j = 0; j < n_dof; j++) {
            size_t f = frf_of[j];
            int other = by_ref != flip[j];
            int en = other ? set->ref_node[f] : set->resp_node[f];
            int ed = other ? set->ref_dir[f] : set->resp_dir[f];
            if (en == dn && ed == dd)
                break;
        }
        if (j < n_dof)
            continue;
        flip[n_dof] = 1;
        frf_of[n_dof++] = i;
    }
    ema_mode_set *ms = NULL;
    ema_status st = ema_mode_set_alloc(&ms, fit->n_modes, n_dof, err);
    if (st) {
        free(frf_of), free(ord), free(flip);
        return st;
    }
    ema_strlcpy(ms->method, method ? method : "", sizeof ms->method);
    ema_strlcpy(ms->frf_type, ema_frf_type_name(set->type), sizeof ms->frf_type);
    ms->band_hz[0] = fit->band_hz[0];
    ms->band_hz[1] = fit->band_hz[1];
    ema_strlcpy(ms->scaling, dp_frf != SIZE_MAX ? "mass-normalised" : "unit-max",
                sizeof ms->scaling);
    for (size_t j = 0; j < n_dof; j++) {
        size_t f = frf_of[j];
        int other = by_ref != flip[j];
        ms->dof_node[j] = other ? set->ref_node[f] : set->resp_node[f];
        ms->dof_dir[j] = other ? set->ref_dir[f] : set->resp_dir[f];
    }
    for (size_t r = 0; r < fit->n_modes; r++)
        ord[r].f = cabs(ema_modal_unwindow(fit->lambda[r], set->exp_window_tau_s)), ord[r].r = r;
    qsort(ord, fit->n_modes, sizeof *ord, cmp_fidx);
    for (size_t k = 0; k < fit->n_modes; k++) {
        size_t r = ord[k].r;
        ema_mode *md = &ms->modes[k];
        double complex lt = ema_modal_unwindow(fit->lambda[r], set->exp_window_tau_s);
        md->index = (int)k + 1;
        md->frequency_hz = cabs(lt) / TWO_PI;
        md->damping_ratio = -creal(lt) / cabs(lt);
        double complex two_iwd = 2.0 * I * cimag(fit->lambda[r]);
        if (dp_frf != SIZE_MAX) {
            double complex root = csqrt(two_iwd * fit->residue[frf_of[dp_frf] + r * nf]);
            for (size_t j = 0; j < n_dof; j++)
                md->shape[j] = root != 0 ? two_iwd * fit->residue[frf_of[j] + r * nf] / root : 0;
        } else {
            size_t jm = 0;
            for (size_t j = 0; j < n_dof; j++)
                if (cabs(fit->residue[frf_of[j] + r * nf]) >
                    cabs(fit->residue[frf_of[jm] + r * nf]))
                    jm = j;
            double complex s = fit->residue[frf_of[jm] + r * nf];
            for (size_t j = 0; j < n_dof; j++)
                md->shape[j] = s != 0 ? fit->residue[frf_of[j] + r * nf] / s : 0;
        }
        ema_modal_mpc_mpd(md->shape, n_dof, &md->mpc, &md->mpd_deg);
    }
    free(frf_of), free(ord), free(flip);
    if (set->n_points && (st = ema_mode_set_set_points(ms, set->points, set->n_points, err))) {
        ema_mode_set_free(ms);
        return st;
    }
    *out = ms;
    return EMA_OK;
}
