/* Poly-reference least-squares complex frequency-domain (pLSCF, PolyMAX) pole estimation over a
 * range of model orders: real reduced normal equations built from lag sums, one incremental
 * reduction for every order, poles and participation factors from the block companion matrix.
 * See docs/modal.md. */
#include <lapacke.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ema/modal.h"
#include "internal.h"
#include "modal_private.h"

#define TWO_PI 6.283185307179586

/* Outputs x m arrangement: FRF of output o and matrix index c at frf[o * m + c]. */
typedef struct layout {
    size_t m, n_out;
    size_t *frf;
} layout;

static int same_dof(int n1, int d1, int n2, int d2)
{
    return n1 == n2 && d1 == d2;
}

/* Arrangement of the set's FRFs for cfg; frf allocated (free it) unless NULL is passed. */
static ema_status make_layout(const ema_frf_set *s, const ema_modal_config *cfg, layout *lo,
                              int want_map)
{
    size_t n = s->n_frf;
    size_t *resp = ema_calloc(n, sizeof *resp), *ref = ema_calloc(n, sizeof *ref);
    lo->frf = NULL;
    if (!resp || !ref) {
        free(resp), free(ref);
        return EMA_ENOMEM;
    }
    size_t n_resp = 0, n_ref = 0;
    for (size_t i = 0; i < n; i++) {
        size_t r, q;
        for (r = 0; r < i; r++)
            if (same_dof(s->resp_node[i], s->resp_dir[i], s->resp_node[r], s->resp_dir[r]))
                break;
        resp[i] = r < i ? resp[r] : n_resp++;
        for (q = 0; q < i; q++)
            if (same_dof(s->ref_node[i], s->ref_dir[i], s->ref_node[q], s->ref_dir[q]))
                break;
        ref[i] = q < i ? ref[q] : n_ref++;
    }
    int grid = cfg->polyreference && n_resp > 1 && n_ref > 1 && n_resp * n_ref == n;
    for (size_t i = 0; grid && i < n; i++)
        for (size_t j = 0; j < i; j++)
            if (resp[i] == resp[j] && ref[i] == ref[j]) {
                grid = 0;
                break;
            }
    if (grid) {
        /* m = the chosen side; swap so that ref[] indexes it */
        int swap = cfg->plscf_dimension == EMA_PLSCF_DIM_LARGER ? n_resp > n_ref
                   : cfg->plscf_dimension == EMA_PLSCF_DIM_SMALLER ? n_resp < n_ref
                                                                   : 0;
        if (swap) {
            size_t *t = resp;
            resp = ref;
            ref = t;
            size_t tn = n_resp;
            n_resp = n_ref;
            n_ref = tn;
        }
        lo->m = n_ref;
        lo->n_out = n_resp;
    } else {
        lo->m = 1;
        lo->n_out = n;
        for (size_t i = 0; i < n; i++)
            resp[i] = i, ref[i] = 0;
    }
    if (want_map) {
        lo->frf = ema_calloc(lo->m * lo->n_out, sizeof *lo->frf);
        if (!lo->frf) {
            free(resp), free(ref);
            return EMA_ENOMEM;
        }
        for (size_t i = 0; i < n; i++)
            lo->frf[resp[i] * lo->m + ref[i]] = i;
    }
    free(resp), free(ref);
    return EMA_OK;
}

size_t ema_plscf_dimension(const ema_frf_set *set, const ema_modal_config *cfg_in)
{
    ema_modal_config cfg = cfg_in ? *cfg_in : ema_modal_config_default();
    layout lo;
    if (!set || make_layout(set, &cfg, &lo, 0))
        return 1;
    return lo.m;
}

int ema_plscf_default_order_max(const ema_frf_set *set, const ema_modal_config *cfg)
{
    size_t m = ema_plscf_dimension(set, cfg);
    size_t p = (120 + m - 1) / m;
    return p < 12 ? 12 : p > 60 ? 60 : (int)p;
}

/* Per-output weights w^2 per line (n_out x N, line k of output o at w2[k + o N]), mean 1:
 * unit, or 1/variance with var(H) ~ |H|^2 (1 - g^2) / g^2 averaged over the output's FRFs. */
static void weights(const ema_frf_set *s, const layout *lo, size_t k0, size_t N, int mode,
                    double *w2)
{
    size_t nt = lo->n_out * N;
    for (size_t i = 0; i < nt; i++)
        w2[i] = 1;
    if (mode != EMA_PLSCF_WEIGHT_COHERENCE || !s->coherence)
        return;
    double sum = 0;
    size_t cnt = 0;
    for (size_t o = 0; o < lo->n_out; o++)
        for (size_t k = 0; k < N; k++) {
            double var = 0;
            for (size_t c = 0; c < lo->m; c++) {
                size_t f = lo->frf[o * lo->m + c];
                double g = s->coherence[k0 + k + f * s->n_freq];
                double complex h = s->h[k0 + k + f * s->n_freq];
                if (!(g > 1e-3))
                    g = 1e-3;
                if (g > 0.9999)
                    g = 0.9999;
                var += creal(h * conj(h)) * (1 - g) / g;
            }
            var /= (double)lo->m;
            w2[k + o * N] = var > 0 && isfinite(var) ? 1 / var : 0;
            if (w2[k + o * N] > 0)
                sum += w2[k + o * N], cnt++;
        }
    if (cnt == 0) {
        for (size_t i = 0; i < nt; i++)
            w2[i] = 1;
        return;
    }
    double mean = sum / (double)cnt;
    for (size_t i = 0; i < nt; i++)
        w2[i] /= mean;
}

/* Right and left null vectors of A(z) = sum_{j<=p} z^j A_j (A_j[a, c] = alpha[j m + a + c ld],
 * A_p = I) at an eigenvalue z: two steps of inverse iteration on the LU factors of A(z).
 * v: A v = 0; u: u^T A = 0 (A^H conj(u) = 0). az: m x m work, ipiv: m. */
static void null_vectors(const double *alpha, size_t ld, size_t p, size_t m, double complex z,
                         double complex *az, lapack_int *ipiv, double complex *v,
                         double complex *u)
{
    for (size_t c = 0; c < m; c++)
        for (size_t a = 0; a < m; a++) {
            double complex acc = 0;
            for (size_t j = p + 1; j-- > 0;)
                acc = acc * z + alpha[j * m + a + c * ld];
            az[a + c * m] = acc;
        }
    if (m == 1) {
        v[0] = u[0] = 1;
        return;
    }
    LAPACKE_zgetrf(LAPACK_COL_MAJOR, (lapack_int)m, (lapack_int)m, az, (lapack_int)m, ipiv);
    double big = 0;
    for (size_t a = 0; a < m; a++)
        if (cabs(az[a + a * m]) > big)
            big = cabs(az[a + a * m]);
    for (size_t a = 0; a < m; a++) /* an exact zero pivot: the null direction itself */
        if (cabs(az[a + a * m]) < 1e-300 + 1e-16 * big)
            az[a + a * m] = 1e-16 * (big > 0 ? big : 1);
    for (size_t a = 0; a < m; a++) {
        v[a] = 1.0 + 0.37 * (double)a / (double)m;
        u[a] = 1.0 - 0.29 * (double)a / (double)m;
    }
    for (int it = 0; it < 2; it++) {
        LAPACKE_zgetrs(LAPACK_COL_MAJOR, 'N', (lapack_int)m, 1, az, (lapack_int)m, ipiv, v,
                       (lapack_int)m);
        LAPACKE_zgetrs(LAPACK_COL_MAJOR, 'C', (lapack_int)m, 1, az, (lapack_int)m, ipiv, u,
                       (lapack_int)m);
        double nv = 0, nu = 0;
        for (size_t a = 0; a < m; a++)
            nv += creal(v[a] * conj(v[a])), nu += creal(u[a] * conj(u[a]));
        nv = nv > 0 && isfinite(nv) ? 1 / sqrt(nv) : 0;
        nu = nu > 0 && isfinite(nu) ? 1 / sqrt(nu) : 0;
        for (size_t a = 0; a < m; a++)
            v[a] *= nv, u[a] *= nu;
    }
    for (size_t a = 0; a < m; a++)
        u[a] = conj(u[a]);
}

ema_status ema_plscf_poles(const ema_frf_set *set, const ema_modal_config *cfg_in,
                           ema_stab_diagram **out, ema_error *err)
{
    ema_modal_config cfg = cfg_in ? *cfg_in : ema_modal_config_default();
    *out = NULL;
    ema_status st = ema_modal_config_check(&cfg, err);
    if (st)
        return st;
    size_t k0, N;
    if ((st = ema_modal_band_lines(set, cfg.band_hz, 8, &k0, &N, err)))
        return st;
    layout lo;
    if (make_layout(set, &cfg, &lo, 1))
        return ema_fail(err, EMA_ENOMEM, "pLSCF: out of memory");
    const size_t m = lo.m, no = lo.n_out, pmax = (size_t)cfg.order_max;
    const size_t np1 = pmax + 1, na = np1 * m; /* unknowns of one column of A_0..A_p */

    /* Per column of the denominator: no (p + 1) numerator and (p + 1) m - m denominator
     * coefficients against 2 no N real equations. */
    if ((double)np1 * (double)(no + m) > 2.0 * (double)no * (double)N) {
        free(lo.frf);
        return ema_fail(err, EMA_EINVAL,
                        "pLSCF: %zu lines x %zu outputs give too few equations for model order "
                        "%zu with %zu x %zu coefficient matrices (lower --order-max or widen the "
                        "band)", N, no, pmax, m, m);
    }
    if (na > 4000 || pmax * m > 3000) {
        free(lo.frf);
        return ema_fail(err, EMA_EINVAL,
                        "pLSCF: model order %zu with %zu x %zu coefficient matrices gives %zu "
                        "poles: expected at most 3000 (lower --order-max)", pmax, m, m, pmax * m);
    }

    /* Band-pass sampling: the band [f_lo, f_hi] (width W) lies inside [k B, (k + 1) B] with
     * k = floor(f_lo / W) and B = f_hi / (k + 1) >= W; dt = 1/(2 B) maps it onto the angles
     * [k pi, (k + 1) pi] of z = exp(i w dt), which with the real coefficients' mirror image
     * cover as much of the unit circle as possible (a well-conditioned polynomial basis). */
    const double f_lo = ema_frf_set_freq(set, k0), f_hi = ema_frf_set_freq(set, k0 + N - 1);
    const double width = f_hi - f_lo;
    double kfold = floor(f_lo / width * (1 + 1e-12));
    const double bw = f_hi / (kfold + 1), dt = 1.0 / (2 * bw);

    double *cs = NULL, *sn = NULL, *w2 = NULL, *Rr = NULL, *L = NULL, *U = NULL, *M = NULL,
           *T = NULL, *A11 = NULL, *alpha = NULL, *comp = NULL, *wr = NULL, *wi = NULL, *beta = NULL, *tmp = NULL, *Pre = NULL, *Pim = NULL;
    double complex *lam = NULL, *vec = NULL, *hb = NULL, *vv = NULL, *az = NULL;
    lapack_int *ipiv = NULL;
    ema_diag_builder bld = {0};
    const size_t Pmax = pmax * m, vlen = no * m;
    cs = ema_calloc(np1 * N, sizeof *cs);
    sn = ema_calloc(np1 * N, sizeof *sn);
    w2 = ema_calloc(no * N, sizeof *w2);
    Rr = ema_calloc(np1 * no, sizeof *Rr);
    L = ema_calloc(np1 * np1 * no, sizeof *L);
    U = ema_calloc(np1 * na * no, sizeof *U);
    M = ema_calloc(na * na, sizeof *M);
    T = ema_calloc(2 * np1 * m * m, sizeof *T);
    Pre = ema_calloc(N * m * m, sizeof *Pre);
    Pim = ema_calloc(N * m * m, sizeof *Pim);
    hb = ema_calloc(N * no * m, sizeof *hb);
    A11 = ema_calloc(Pmax * Pmax, sizeof *A11);
    alpha = ema_calloc(na * m, sizeof *alpha);
    comp = ema_calloc(Pmax * Pmax, sizeof *comp);
    wr = ema_calloc(Pmax, sizeof *wr);
    wi = ema_calloc(Pmax, sizeof *wi);
    beta = ema_calloc(np1 * m * no, sizeof *beta);
    tmp = ema_calloc(np1 * m, sizeof *tmp);
    lam = ema_calloc(Pmax, sizeof *lam);
    vec = ema_calloc(Pmax * vlen, sizeof *vec);
    vv = ema_calloc(2 * m, sizeof *vv);
    az = ema_calloc(m * m, sizeof *az);
    ipiv = ema_calloc(m, sizeof *ipiv);
    if (!cs || !sn || !w2 || !Rr || !L || !U || !M || !T || !Pre || !Pim || !hb || !A11 ||
        !alpha || !comp || !wr || !wi || !beta || !tmp || !lam || !vec || !vv || !az || !ipiv) {
        st = ema_fail(err, EMA_ENOMEM, "pLSCF: out of memory (order %zu, %zu x %zu matrices)",
                      pmax, m, m);
        goto done;
    }

    /* Data of the band, output o and index c at hb[k + (o m + c) N], scaled so that the
     * denominator and numerator blocks of the normal matrix have comparable diagonals. */
    weights(set, &lo, k0, N, cfg.plscf_weighting, w2);
    {
        double sw = 0, sh = 0;
        for (size_t o = 0; o < no; o++)
            for (size_t c = 0; c < m; c++) {
                const double complex *h = set->h + k0 + lo.frf[o * m + c] * set->n_freq;
                for (size_t k = 0; k < N; k++) {
                    hb[k + (o * m + c) * N] = h[k];
                    sh += w2[k + o * N] * creal(h[k] * conj(h[k]));
                    sw += w2[k + o * N];
                }
            }
        double sc = sh > 0 ? sqrt(sw * (double)m / sh) : 1;
        if (!isfinite(sc) || sc <= 0)
            sc = 1;
        for (size_t i = 0; i < N * no * m; i++)
            hb[i] *= sc;
    }
    /* Basis: cos and sin of d theta_k, theta_k = 2 pi f_k dt, lags d = 0..pmax; the clear
     * diagram variant uses z = exp(-i w dt) (sin negated) and maps its roots back by 1/z. */
    const int clean = cfg.plscf_clear_diagram != 0;
    const double bsign = clean ? -1 : 1;
    for (size_t k = 0; k < N; k++) {
        double th = TWO_PI * ema_frf_set_freq(set, k0 + k) * dt;
        th = fmod(th, TWO_PI);
        for (size_t d = 0; d < np1; d++) {
            cs[k + d * N] = cos((double)d * th);
            sn[k + d * N] = bsign * sin((double)d * th);
        }
    }

    /* T = sum_o Re Y_o^H Y_o: block (i, j) = Re G(j - i), G(d) = sum_k e^{i d th} P_k,
     * P_k = sum_o w^2 H_o^H H_o (m x m). Re G(d)[a,b] = C_d[a,b] - D_d[a,b] with
     * C_d = sum cos Re P (symmetric), D_d = sum sin Im P (antisymmetric); Re G(-d) = Re G(d)^T.
     * T holds Re G(d) for d = 0..pmax, each m x m column-major at T + d m m. */
    for (size_t o = 0; o < no; o++)
        for (size_t a = 0; a < m; a++)
            for (size_t b = a; b < m; b++) {
                const double complex *ha = hb + (o * m + a) * N, *hh = hb + (o * m + b) * N;
                double *pr = Pre + (a + b * m) * N, *pi = Pim + (a + b * m) * N;
                const double *w = w2 + o * N;
                for (size_t k = 0; k < N; k++) {
                    double complex p = w[k] * conj(ha[k]) * hh[k];
                    pr[k] += creal(p);
                    pi[k] += cimag(p);
                }
            }
    for (size_t d = 0; d < np1; d++) {
        const double *c = cs + d * N, *s = sn + d * N;
        double *G = T + d * m * m;
        for (size_t a = 0; a < m; a++)
            for (size_t b = a; b < m; b++) {
                const double *pr = Pre + (a + b * m) * N, *pi = Pim + (a + b * m) * N;
                double cc = 0, dd = 0;
                for (size_t k = 0; k < N; k++) {
                    cc += c[k] * pr[k];
                    dd += s[k] * pi[k];
                }
                /* Re P, Im P at (b, a) are Re P(a,b), -Im P(a,b) */
                G[a + b * m] = cc - dd;
                G[b + a * m] = cc + dd;
            }
    }
    for (size_t i = 0; i < np1; i++)
        for (size_t j = 0; j < np1; j++) {
            const double *G = T + (j >= i ? j - i : i - j) * m * m;
            for (size_t a = 0; a < m; a++)
                for (size_t b = 0; b < m; b++)
                    M[(i * m + a) + (j * m + b) * na] = j >= i ? G[a + b * m] : G[b + a * m];
        }

    /* Per output: R_o (Toeplitz, Re sum w^2 e^{i (j - i) th}), its Cholesky factor L_o, and
     * U_o = L_o^-1 S_o with S_o[i, j m + c] = -Re F_o(j - i)[c], F_o(d) = sum_k w^2 e^{i d th} H_o.
     * The reduced matrix of order p is the leading (p + 1) m block of
     * T - sum_o sum_{i <= p} u_oi^T u_oi (u_oi = row i of U_o): L_o^-1 is lower triangular, so
     * the order-p factors are the leading blocks of the highest order's. */
    for (size_t o = 0; o < no; o++) {
        const double *w = w2 + o * N;
        double *r = Rr + o * np1, *Lo = L + o * np1 * np1, *Uo = U + o * np1 * na;
        for (size_t d = 0; d < np1; d++) {
            double acc = 0;
            for (size_t k = 0; k < N; k++)
                acc += w[k] * cs[k + d * N];
            r[d] = acc;
        }
        for (size_t i = 0; i < np1; i++)
            for (size_t j = 0; j < np1; j++)
                Lo[i + j * np1] = r[j >= i ? j - i : i - j];
        lapack_int info = LAPACKE_dpotrf(LAPACK_COL_MAJOR, 'L', (lapack_int)np1, Lo,
                                         (lapack_int)np1);
        if (info != 0) {
            st = ema_fail(err, info < 0 ? EMA_EINTERNAL : EMA_ESINGULAR,
                          "pLSCF: the numerator normal matrix of output %zu is singular "
                          "(info %d): too few lines with non-zero weight", o + 1, (int)info);
            goto done;
        }
        for (size_t c = 0; c < m; c++) {
            const double complex *h = hb + (o * m + c) * N;
            for (size_t d = 0; d < np1; d++) {
                double ca = 0, sb = 0;
                const double *cd = cs + d * N, *sd = sn + d * N;
                for (size_t k = 0; k < N; k++) {
                    ca += cd[k] * w[k] * creal(h[k]);
                    sb += sd[k] * w[k] * cimag(h[k]);
                }
                /* Re F(d) = ca - sb, Re F(-d) = ca + sb */
                for (size_t i = 0; i + d < np1; i++) {
                    Uo[i + ((i + d) * m + c) * np1] = -(ca - sb);
                    Uo[(i + d) + (i * m + c) * np1] = -(ca + sb);
                }
            }
        }
        info = LAPACKE_dtrtrs(LAPACK_COL_MAJOR, 'L', 'N', 'N', (lapack_int)np1, (lapack_int)na,
                              Lo, (lapack_int)np1, Uo, (lapack_int)np1);
        if (info != 0) {
            st = ema_fail(err, EMA_EINTERNAL, "pLSCF: triangular solve failed (info %d)",
                          (int)info);
            goto done;
        }
    }

    if ((st = ema_diag_begin(&bld, "plscf", set, &cfg, k0, N, vlen, err)))
        goto done;
    bld.d->order_max = 0;
    size_t rows_done = 0; /* rows i < rows_done of every U_o are subtracted from M */
    for (size_t p = (size_t)cfg.order_min; p <= pmax; p += (size_t)cfg.order_step) {
        size_t n1 = (p + 1) * m, P = p * m;
        for (; rows_done <= p; rows_done++) {
            size_t i = rows_done;
            for (size_t o = 0; o < no; o++) {
                const double *Uo = U + o * np1 * na;
                for (size_t b = 0; b < na; b++) {
                    double ub = Uo[i + b * np1];
                    if (ub == 0)
                        continue;
                    double *col = M + b * na;
                    for (size_t a = 0; a <= b; a++)
                        col[a] -= Uo[i + a * np1] * ub;
                }
            }
        }
        /* A_p = I: M11 alpha = -M12 over the leading P unknowns (Jacobi-scaled Cholesky). */
        for (size_t b = 0; b < P; b++)
            for (size_t a = 0; a <= b; a++)
                A11[a + b * P] = M[a + b * na];
        double *scl = tmp; /* tmp holds n1 >= P entries */
        for (size_t a = 0; a < P; a++) {
            double dg = M[a + a * na];
            scl[a] = dg > 0 ? 1 / sqrt(dg) : 1;
        }
        for (size_t b = 0; b < P; b++)
            for (size_t a = 0; a <= b; a++)
                A11[a + b * P] *= scl[a] * scl[b];
        for (size_t c = 0; c < m; c++)
            for (size_t a = 0; a < P; a++)
                alpha[a + c * n1] = -M[a + (P + c) * na] * scl[a];
        lapack_int info = LAPACKE_dposv(LAPACK_COL_MAJOR, 'U', (lapack_int)P, (lapack_int)m, A11,
                                        (lapack_int)P, alpha, (lapack_int)n1);
        if (info != 0) {
            if (info < 0) {
                st = ema_fail(err, EMA_EINTERNAL, "pLSCF: dposv failed (info %d)", (int)info);
                goto done;
            }
            continue; /* not numerically positive definite at this order */
        }
        for (size_t c = 0; c < m; c++) {
            for (size_t a = 0; a < P; a++)
                alpha[a + c * n1] *= scl[a];
            for (size_t a = 0; a < m; a++)
                alpha[P + a + c * n1] = a == c;
        }
        /* Block companion matrix of A(z) = sum_j z^j A_j, A_j[a, c] = alpha[j m + a, c]. */
        memset(comp, 0, P * P * sizeof *comp);
        for (size_t r = 0; r + m < P; r++)
            comp[r + (r + m) * P] = 1;
        for (size_t j = 0; j < p; j++)
            for (size_t a = 0; a < m; a++)
                for (size_t c = 0; c < m; c++)
                    comp[(P - m + a) + (j * m + c) * P] = -alpha[j * m + a + c * n1];
        info = LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'N', (lapack_int)P, comp, (lapack_int)P, wr,
                             wi, NULL, 1, NULL, 1);
        if (info != 0) {
            if (info < 0) {
                st = ema_fail(err, EMA_EINTERNAL, "pLSCF: eigenvalues failed (info %d)",
                              (int)info);
                goto done;
            }
            continue;
        }
        /* Numerators: beta_o = -R_o^-1 S_o alpha = -L_o^-T (U_o alpha), (p + 1) x m each. */
        for (size_t o = 0; o < no; o++) {
            const double *Uo = U + o * np1 * na;
            double *bo = beta + o * np1 * m;
            for (size_t c = 0; c < m; c++)
                for (size_t i = 0; i <= p; i++) {
                    double acc = 0;
                    for (size_t a = 0; a < n1; a++)
                        acc += Uo[i + a * np1] * alpha[a + c * n1];
                    bo[i + c * (p + 1)] = -acc;
                }
            info = LAPACKE_dtrtrs(LAPACK_COL_MAJOR, 'L', 'T', 'N', (lapack_int)(p + 1),
                                  (lapack_int)m, L + o * np1 * np1, (lapack_int)np1, bo,
                                  (lapack_int)(p + 1));
            if (info != 0) {
                st = ema_fail(err, EMA_EINTERNAL, "pLSCF: triangular solve failed (info %d)",
                              (int)info);
                goto done;
            }
        }
        /* Poles: z = exp(lambda dt); of each conjugate pair the one whose angle, unfolded,
         * falls in [k pi, (k + 1) pi] is the pole of the band. */
        for (size_t j = 0; j < P; j++) {
            double complex z = wr[j] + I * wi[j];
            double complex zp = clean ? 1 / z : z;
            double t = carg(zp) - kfold * M_PI;
            t = fmod(t, TWO_PI);
            if (t < 0)
                t += TWO_PI;
            lam[j] = NAN;
            memset(vec + j * vlen, 0, vlen * sizeof *vec);
            if (wi[j] == 0 || t > M_PI || cabs(z) <= 0)
                continue;
            double complex l = log(cabs(zp)) / dt + I * (kfold * M_PI + t) / dt;
            lam[j] = l;
            double fd = cimag(l) / TWO_PI;
            if (creal(l) >= 0 || fd < f_lo || fd > f_hi)
                continue;
            /* right and left null vectors of A(z): A(z) v = 0, u^T A(z) = 0 */
            double complex *v = vv, *u = vv + m;
            null_vectors(alpha, n1, p, m, z, az, ipiv, v, u);
            /* residue direction: psi_o = B_o(z) v, the vector psi u^T */
            for (size_t o = 0; o < no; o++) {
                const double *bo = beta + o * np1 * m;
                double complex psi = 0;
                for (size_t i = p + 1; i-- > 0;) {
                    double complex q = 0;
                    for (size_t c = 0; c < m; c++)
                        q += bo[i + c * (p + 1)] * v[c];
                    psi = psi * z + q;
                }
                for (size_t c = 0; c < m; c++)
                    vec[j * vlen + o * m + c] = psi * u[c];
            }
        }
        if ((st = ema_diag_push_order(&bld, set, &cfg, (int)p, lam, vec, P, err)))
            goto done;
    }
    if (bld.d->order_max == 0)
        bld.d->order_max = cfg.order_min;
    st = ema_diag_end(&bld, &cfg, out, err);

done:
    if (bld.d)
        ema_stab_diagram_free(bld.d);
    free(cs), free(sn), free(w2), free(Rr), free(L), free(U), free(M), free(T), free(Pre);
    free(Pim), free(hb), free(A11), free(alpha), free(comp), free(wr), free(wi);
    free(beta), free(tmp), free(lam), free(vec), free(vv), free(az), free(ipiv), free(lo.frf);
    return st;
}
