/* The in-plane tire model, solver layer: the closed form of the continuous model, the
 * finite-difference model (assembly, the dense and the DFT (block-circulant) eigen paths) and
 * transfer functions by modal superposition or a direct solve (docs/tire-model.md). Extended
 * models are solved by tire_effects.c; parameters and the file are in tire.c. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <lapacke.h>

#include "ema/tire.h"
#include "ema/tire_effects.h"
#include "fftw_private.h"
#include "internal.h"
#include "tire_private.h"

static const char *const family_names[2] = {"same-direction", "opposite-direction"};

/* Lower and upper eigenvalues (rad^2/s^2) of [k11, -k1; -k1, k22] - l diag(mt, ms) and the
 * amplitude ratios V/W; the lower root from the product of the roots (no cancellation). */
static void roots_2x2(double k11, double k1, double k22, double mt, double ms, double l[2],
                      double r[2])
{
    double a = k11 / mt, d = k22 / ms, c2 = k1 * k1 / (mt * ms);
    l[1] = 0.5 * (a + d) + sqrt(0.25 * (a - d) * (a - d) + c2);
    l[0] = (a * d - c2) / l[1];
    for (int i = 0; i < 2; i++)
        r[i] = k1 / (k22 - l[i] * ms);
}

/* FD symbol of -d^2/ds^2 for harmonic n: (2 - 2 cos(2 pi n / N)) / ds^2 = (2 sin(pi n/N)/ds)^2. */
static double fd_kappa2(const ema_tire_params *p, int N, int n)
{
    double ds = 2.0 * M_PI * p->belt_radius_m / N;
    double s = 2.0 * sin(M_PI * (double)n / N) / ds;
    return s * s;
}

static void harmonic_roots(const ema_tire_params *p, double kappa2, double l[2], double r[2])
{
    double k11 = p->bending_stiffness_n_m2 * kappa2 * kappa2 + p->tension_n * kappa2 +
                 p->k1_n_per_m2;
    roots_2x2(k11, p->k1_n_per_m2, p->k1_n_per_m2 + p->k2_n_per_m2, p->tread_mass_kg_per_m,
              p->sidewall_mass_kg_per_m, l, r);
}

static double l_to_hz(double l)
{
    return sqrt(fmax(l, 0.0)) / (2.0 * M_PI);
}

/* ---- continuous model: closed form per wavenumber ---- */

/* Eigenvalues l[0] <= l[1] (rad^2/s^2) of [k11, -k1; -k1, k1 + k2] - l diag(m_t, m_s).
 * The product of the roots is det K / (m_t m_s): the lower root comes from it, free of the
 * cancellation of the quadratic formula. */
static void roots_2x2_l(double k11, double k1, double k22, double mt, double ms, double l[2])
{
    double a = k11 / mt, d = k22 / ms;
    double c2 = k1 * k1 / (mt * ms);
    double half_sum = 0.5 * (a + d);
    double disc = sqrt(0.25 * (a - d) * (a - d) + c2);
    l[1] = half_sum + disc;
    double det = a * d - c2;
    l[0] = l[1] > 0 ? det / l[1] : 0.0;
}

ema_status ema_tire_continuous(const ema_tire_params *p, int n, double f_hz[2], double ratio[2],
                               ema_error *err)
{
    ema_status st = ema_tire_params_check(p, err);
    if (st != EMA_OK)
        return st;
    if (n < 0)
        return ema_fail(err, EMA_EINVAL, "wavenumber n = %d: expected >= 0", n);
    double kappa = (double)n / p->belt_radius_m;
    double k2 = kappa * kappa;
    double k11 = p->bending_stiffness_n_m2 * k2 * k2 + p->tension_n * k2 + p->k1_n_per_m2;
    double k22 = p->k1_n_per_m2 + p->k2_n_per_m2;
    double l[2];
    roots_2x2_l(k11, p->k1_n_per_m2, k22, p->tread_mass_kg_per_m, p->sidewall_mass_kg_per_m, l);
    for (int i = 0; i < 2; i++) {
        f_hz[i] = sqrt(fmax(l[i], 0.0)) / (2.0 * M_PI);
        if (ratio)
            ratio[i] = p->k1_n_per_m2 / (k22 - l[i] * p->sidewall_mass_kg_per_m);
    }
    return EMA_OK;
}

/* ---- finite differences: the stencil symbols per harmonic ---- */

ema_status ema_tire_fd_harmonic(const ema_tire_params *p, int n_segments, int n, double f_hz[2],
                                double ratio[2], ema_error *err)
{
    ema_status st = ema_tire_params_check(p, err);
    if (st)
        return st;
    if (n_segments < 3)
        return ema_fail(err, EMA_EINVAL, "n_segments = %d: expected >= 3", n_segments);
    if (n < 0 || n > n_segments / 2)
        return ema_fail(err, EMA_EINVAL, "wavenumber n = %d: expected 0..n_segments/2 = %d", n,
                        n_segments / 2);
    double l[2], r[2];
    harmonic_roots(p, fd_kappa2(p, n_segments, n), l, r);
    for (int i = 0; i < 2; i++) {
        f_hz[i] = l_to_hz(l[i]);
        if (ratio)
            ratio[i] = r[i];
    }
    return EMA_OK;
}

ema_status ema_tire_fd_spectrum(const ema_tire_params *p, int n_segments, double *f_same_hz,
                                double *f_opposite_hz, ema_error *err)
{
    ema_status st = ema_tire_params_check(p, err);
    if (st)
        return st;
    if (n_segments < 3)
        return ema_fail(err, EMA_EINVAL, "n_segments = %d: expected >= 3", n_segments);
    for (int n = 0; n <= n_segments / 2; n++) {
        double l[2], r[2];
        harmonic_roots(p, fd_kappa2(p, n_segments, n), l, r);
        f_same_hz[n] = l_to_hz(l[0]);
        f_opposite_hz[n] = l_to_hz(l[1]);
    }
    return EMA_OK;
}

/* ---- the model ---- */

void ema_tire_fd_free(ema_tire_fd *fd)
{
    if (!fd)
        return;
    free(fd->tread_mass_kg);
    free(fd->sidewall_mass_kg);
    free(fd->bending_stiffness_n_m2);
    free(fd->tension_n);
    free(fd->k1_n_per_m);
    free(fd->k2_n_per_m);
    free(fd);
}

ema_status ema_tire_fd_alloc(const ema_tire_params *p, int n_segments, ema_tire_fd **out,
                             ema_error *err)
{
    *out = NULL;
    ema_status st = ema_tire_params_check(p, err);
    if (st)
        return st;
    if (n_segments < 3)
        return ema_fail(err, EMA_EINVAL, "n_segments = %d: expected >= 3", n_segments);
    ema_tire_fd *fd = ema_calloc(1, sizeof *fd);
    if (!fd)
        return ema_fail(err, EMA_ENOMEM, "tire FD model: out of memory");
    size_t N = (size_t)n_segments;
    fd->n_segments = n_segments;
    fd->params = *p;
    double ds = 2.0 * M_PI * p->belt_radius_m / n_segments;
    fd->segment_length_m = ds;
    double **arr[6] = {&fd->tread_mass_kg, &fd->sidewall_mass_kg, &fd->bending_stiffness_n_m2,
                       &fd->tension_n, &fd->k1_n_per_m, &fd->k2_n_per_m};
    double val[6] = {p->tread_mass_kg_per_m * ds, p->sidewall_mass_kg_per_m * ds,
                     p->bending_stiffness_n_m2, p->tension_n, p->k1_n_per_m2 * ds,
                     p->k2_n_per_m2 * ds};
    for (int a = 0; a < 6; a++) {
        *arr[a] = ema_calloc(N, sizeof(double));
        if (!*arr[a]) {
            ema_tire_fd_free(fd);
            return ema_fail(err, EMA_ENOMEM, "tire FD model of %d segments: out of memory",
                            n_segments);
        }
        for (size_t i = 0; i < N; i++)
            (*arr[a])[i] = val[a];
    }
    *out = fd;
    return EMA_OK;
}

ema_status ema_tire_fd_check(const ema_tire_fd *fd, ema_error *err)
{
    if (!fd)
        return ema_fail(err, EMA_EINVAL, "tire FD model: NULL");
    if (fd->n_segments < 3)
        return ema_fail(err, EMA_EINVAL, "n_segments = %d: expected >= 3", fd->n_segments);
    if (!(fd->segment_length_m > 0) || !isfinite(fd->segment_length_m))
        return ema_fail(err, EMA_EINVAL, "segment_length_m = %g: expected > 0",
                        fd->segment_length_m);
    struct {
        const char *name;
        const double *v;
        int strict;
    } a[6] = {{"tread_mass_kg", fd->tread_mass_kg, 1},
              {"sidewall_mass_kg", fd->sidewall_mass_kg, 1},
              {"bending_stiffness_n_m2", fd->bending_stiffness_n_m2, 0},
              {"tension_n", fd->tension_n, 0},
              {"k1_n_per_m", fd->k1_n_per_m, 1},
              {"k2_n_per_m", fd->k2_n_per_m, 1}};
    for (int k = 0; k < 6; k++) {
        if (!a[k].v)
            return ema_fail(err, EMA_EINVAL, "%s: NULL array", a[k].name);
        for (int i = 0; i < fd->n_segments; i++) {
            double x = a[k].v[i];
            if (!isfinite(x) || (a[k].strict ? !(x > 0) : !(x >= 0)))
                return ema_fail(err, EMA_EINVAL, "%s[%d] = %g: expected a finite number %s",
                                a[k].name, i, x, a[k].strict ? "> 0" : ">= 0");
        }
    }
    return ema_tire_params_check(&fd->params, err);
}

ema_status ema_tire_fd_assemble(const ema_tire_fd *fd, double *K, size_t ld, double *m,
                                ema_error *err)
{
    ema_status st = ema_tire_fd_check(fd, err);
    if (st)
        return st;
    int N = fd->n_segments;
    size_t n2 = 2 * (size_t)N;
    if (ld < n2)
        return ema_fail(err, EMA_EINVAL, "leading dimension %zu: expected >= 2N = %zu", ld, n2);
    for (size_t j = 0; j < n2; j++)
        memset(K + j * ld, 0, n2 * sizeof *K);
    double ds = fd->segment_length_m;
#define KK(r, c) K[(size_t)(r) + (size_t)(c) * ld]
    for (int i = 0; i < N; i++) {
        /* bending: (EI_i / ds^3) d d^T, d = (1, -2, 1) on (i-1, i, i+1) */
        int idx[3] = {(i + N - 1) % N, i, (i + 1) % N};
        double d[3] = {1.0, -2.0, 1.0};
        double cb = fd->bending_stiffness_n_m2[i] / (ds * ds * ds);
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++)
                KK(idx[a], idx[b]) += cb * d[a] * d[b];
        /* tension on link i -> i+1: (T / ds) g g^T, g = (-1, 1) */
        double ct = fd->tension_n[i] / ds;
        int j = (i + 1) % N;
        KK(i, i) += ct;
        KK(j, j) += ct;
        KK(i, j) -= ct;
        KK(j, i) -= ct;
        /* springs */
        KK(i, i) += fd->k1_n_per_m[i];
        KK(i, N + i) -= fd->k1_n_per_m[i];
        KK(N + i, i) -= fd->k1_n_per_m[i];
        KK(N + i, N + i) += fd->k1_n_per_m[i] + fd->k2_n_per_m[i];
        m[i] = fd->tread_mass_kg[i];
        m[N + i] = fd->sidewall_mass_kg[i];
    }
#undef KK
    return EMA_OK;
}

/* ---- mode sets ---- */

/* One analytic mode: harmonic n, member 0 = cos, 1 = sin. */
typedef struct {
    double f_hz, ratio;
    int family, n, member;
} harm_mode;

static int cmp_harm(const void *a, const void *b)
{
    const harm_mode *x = a, *y = b;
    if (x->f_hz != y->f_hz)
        return x->f_hz < y->f_hz ? -1 : 1;
    if (x->n != y->n)
        return x->n < y->n ? -1 : 1;
    if (x->family != y->family)
        return x->family - y->family;
    return x->member - y->member;
}

/* Modes from per-harmonic closed forms (DFT path or continuous model), sampled at the nodes. */
static ema_status analytic_modes(const ema_tire_params *p, int N, int max_n, int continuous,
                                 ema_mode_set **out, ema_error *err)
{
    size_t count = 0;
    for (int n = 0; n <= max_n; n++)
        count += (n == 0 || 2 * n == N) ? 2 : 4;
    harm_mode *hm = ema_calloc(count, sizeof *hm);
    if (!hm)
        return ema_fail(err, EMA_ENOMEM, "tire modes: out of memory");
    size_t k = 0;
    for (int n = 0; n <= max_n; n++) {
        double l[2], r[2];
        double kappa = (double)n / p->belt_radius_m;
        harmonic_roots(p, continuous ? kappa * kappa : fd_kappa2(p, N, n), l, r);
        int members = (n == 0 || 2 * n == N) ? 1 : 2;
        for (int f = 0; f < 2; f++)
            for (int mb = 0; mb < members; mb++)
                hm[k++] = (harm_mode){l_to_hz(l[f]), r[f], f, n, mb};
    }
    qsort(hm, count, sizeof *hm, cmp_harm);
    ema_mode_set *ms;
    ema_status st = ema_tire_mode_set_new(N, 0, count, &ms, err);
    if (st) {
        free(hm);
        return st;
    }
    double ds = 2.0 * M_PI * p->belt_radius_m / N;
    for (size_t j = 0; j < count; j++) {
        ema_mode *m = &ms->modes[j];
        const harm_mode *h = &hm[j];
        m->frequency_hz = h->f_hz;
        m->damping_ratio = ema_tire_damping_ratio(p, h->family, h->n, h->f_hz);
        ema_strlcpy(m->family, family_names[h->family], sizeof m->family);
        m->n = h->n;
        double sum2 = (h->n == 0 || 2 * h->n == N) ? N : 0.5 * N;
        double A = 1.0 / sqrt(ds * (p->tread_mass_kg_per_m +
                                    p->sidewall_mass_kg_per_m * h->ratio * h->ratio) * sum2);
        for (int i = 0; i < N; i++) {
            double th = 2.0 * M_PI * (double)h->n * i / N;
            double c = h->member ? sin(th) : cos(th);
            m->shape[i] = A * c;
            m->shape[N + i] = A * h->ratio * c;
        }
    }
    free(hm);
    *out = ms;
    return EMA_OK;
}

/* Dominant harmonic of the shape (tread and sidewall power), by real FFTs. */
static int dominant_harmonic(const double *phi, int N, double *buf, fftw_complex *spec,
                             fftw_plan plan)
{
    int best = 0;
    double best_p = -1.0;
    double *acc = buf + N;
    for (int k = 0; k <= N / 2; k++)
        acc[k] = 0.0;
    for (int s = 0; s < 2; s++) {
        memcpy(buf, phi + (size_t)s * N, (size_t)N * sizeof *buf);
        fftw_execute_dft_r2c(plan, buf, spec);
        for (int k = 0; k <= N / 2; k++)
            acc[k] += creal(spec[k]) * creal(spec[k]) + cimag(spec[k]) * cimag(spec[k]);
    }
    for (int k = 0; k <= N / 2; k++)
        if (acc[k] > best_p * (1.0 + 1e-12)) {
            best_p = acc[k];
            best = k;
        }
    return best;
}

/* Projections of the tread part on cos(n theta) and sin(n theta). */
static void project(const double *phi, int N, int n, double *c, double *s)
{
    *c = *s = 0.0;
    for (int i = 0; i < N; i++) {
        double th = 2.0 * M_PI * (double)n * i / N;
        *c += phi[i] * cos(th);
        *s += phi[i] * sin(th);
    }
}

ema_status ema_tire_fd_modes(const ema_tire_fd *fd, int max_wavenumber, ema_mode_set **out,
                             ema_error *err)
{
    *out = NULL;
    ema_status st = ema_tire_fd_check(fd, err);
    if (st)
        return st;
    if (fd->params.effect != EMA_TIRE_EFFECT_NONE) /* extended model: rebuilt from params */
        return ema_tire_effect_modes(&fd->params, fd->n_segments, EMA_TIRE_SOLVER_DENSE,
                                     max_wavenumber, out, err);
    int N = fd->n_segments;
    if (N > EMA_TIRE_MAX_SEGMENTS)
        return ema_fail(err, EMA_EINVAL, "n_segments = %d: expected <= %d for a mode set", N,
                        EMA_TIRE_MAX_SEGMENTS);
    if (max_wavenumber < 0)
        max_wavenumber = N / 2;
    if (max_wavenumber > N / 2)
        return ema_fail(err, EMA_EINVAL,
                        "max_wavenumber = %d: expected <= n_segments / 2 = %d (n_segments = %d "
                        "is too small for the wavenumbers asked)", max_wavenumber, N / 2, N);
    size_t n2 = 2 * (size_t)N;
    double *K = ema_calloc(n2 * n2, sizeof *K), *Z = ema_calloc(n2 * n2, sizeof *Z);
    double *m = ema_calloc(n2, sizeof *m), *w = ema_calloc(n2, sizeof *w);
    int *nn = ema_calloc(n2, sizeof *nn), *fam = ema_calloc(n2, sizeof *fam);
    double *buf = fftw_alloc_real(2 * (size_t)N + 2);
    fftw_complex *spec = fftw_alloc_complex((size_t)N / 2 + 1);
    fftw_plan plan = NULL;
    ema_mode_set *ms = NULL;
    if (!K || !Z || !m || !w || !nn || !fam || !buf || !spec) {
        st = ema_fail(err, EMA_ENOMEM, "tire FD eigenproblem of %zu DOF: out of memory", n2);
        goto done;
    }
    if ((st = ema_tire_fd_assemble(fd, K, n2, m, err)))
        goto done;
    /* mass scaling: A = M^-1/2 K M^-1/2, eigenvectors y, shapes phi = M^-1/2 y */
    for (size_t j = 0; j < n2; j++)
        for (size_t i = 0; i <= j; i++)
            K[i + j * n2] /= sqrt(m[i] * m[j]);
    /* divide and conquer: for all eigenvectors about twice as fast as MRRR (dsyevr) here */
    lapack_int info = LAPACKE_dsyevd(LAPACK_COL_MAJOR, 'V', 'U', (lapack_int)n2, K,
                                     (lapack_int)n2, w);
    if (info < 0) {
        st = ema_fail(err, EMA_EINTERNAL, "dsyevd: argument %d is invalid", (int)-info);
        goto done;
    }
    if (info > 0) {
        st = ema_fail(err, EMA_ENOCONV, "dsyevd: the eigensolver did not converge (info %d)",
                      (int)info);
        goto done;
    }
    memcpy(Z, K, n2 * n2 * sizeof *Z);
    for (size_t j = 0; j < n2; j++)
        for (size_t i = 0; i < n2; i++)
            Z[i + j * n2] /= sqrt(m[i]);
    ema_fftw_lock();
    plan = fftw_plan_dft_r2c_1d(N, buf, spec, FFTW_ESTIMATE);
    ema_fftw_unlock();
    if (!plan) {
        st = ema_fail(err, EMA_EINTERNAL, "FFTW: no plan for a real transform of size %d", N);
        goto done;
    }
    size_t kept = 0;
    for (size_t j = 0; j < n2; j++) {
        const double *phi = Z + j * n2;
        nn[j] = dominant_harmonic(phi, N, buf, spec, plan);
        double dot = 0.0;
        for (int i = 0; i < N; i++)
            dot += phi[i] * phi[N + i];
        fam[j] = dot > 0 ? 0 : 1;
        if (nn[j] <= max_wavenumber)
            kept++;
    }
    /* orient doublets: rotate a degenerate pair of the same harmonic onto cos / sin */
    for (size_t j = 0; j + 1 < n2; j++) {
        if (nn[j] != nn[j + 1] || nn[j] == 0 || 2 * nn[j] == N)
            continue;
        if (fabs(w[j + 1] - w[j]) > 1e-8 * fabs(w[j + 1]))
            continue;
        double *a = Z + j * n2, *b = Z + (j + 1) * n2;
        double ca, sa, cb, sb;
        project(a, N, nn[j], &ca, &sa);
        project(b, N, nn[j], &cb, &sb);
        /* G = [ca cb; sa sb]: new modes (a b) Q0^T with Q0 the orthogonal polar factor of G */
        double rot = ca * sb - cb * sa; /* det G */
        double q11, q12, q21, q22;
        if (rot >= 0) {
            double ph = atan2(sa - cb, ca + sb);
            q11 = cos(ph), q12 = -sin(ph), q21 = sin(ph), q22 = cos(ph);
        } else {
            double ph = atan2(cb + sa, ca - sb);
            q11 = cos(ph), q12 = sin(ph), q21 = sin(ph), q22 = -cos(ph);
        }
        /* (a' b') = (a b) Q0^T: a' = q11 a + q12 b, b' = q21 a + q22 b */
        for (size_t i = 0; i < n2; i++) {
            double x = a[i], y = b[i];
            a[i] = q11 * x + q12 * y;
            b[i] = q21 * x + q22 * y;
        }
        fam[j + 1] = fam[j];
        j++;
    }
    if ((st = ema_tire_mode_set_new(N, 0, kept, &ms, err)))
        goto done;
    size_t k = 0;
    for (size_t j = 0; j < n2; j++) {
        if (nn[j] > max_wavenumber)
            continue;
        double *phi = Z + j * n2;
        double c, s;
        project(phi, N, nn[j], &c, &s);
        double sign;
        if (fabs(c) >= fabs(s))
            sign = c < 0 ? -1.0 : 1.0;
        else
            sign = s < 0 ? -1.0 : 1.0;
        ema_mode *md = &ms->modes[k++];
        md->frequency_hz = l_to_hz(w[j]);
        md->n = nn[j];
        ema_strlcpy(md->family, family_names[fam[j]], sizeof md->family);
        md->damping_ratio = ema_tire_damping_ratio(&fd->params, fam[j], nn[j], md->frequency_hz);
        for (size_t i = 0; i < n2; i++)
            md->shape[i] = sign * phi[i];
    }
    /* within an exact doublet the cos member comes first */
    for (size_t j = 0; j + 1 < kept; j++) {
        ema_mode *a = &ms->modes[j], *b = &ms->modes[j + 1];
        if (a->n != b->n || a->n == 0 || 2 * a->n == N ||
            fabs(a->frequency_hz - b->frequency_hz) > 1e-8 * b->frequency_hz)
            continue;
        double ca, sa;
        double *re = buf;
        for (int i = 0; i < N; i++)
            re[i] = creal(a->shape[i]);
        project(re, N, a->n, &ca, &sa);
        if (fabs(sa) > fabs(ca)) {
            ema_mode t = *a;
            *a = *b;
            *b = t;
            a->index = (int)j + 1;
            b->index = (int)j + 2;
        }
        j++;
    }
    *out = ms;
    ms = NULL;
done:
    if (plan) {
        ema_fftw_lock();
        fftw_destroy_plan(plan);
        ema_fftw_unlock();
    }
    fftw_free(buf);
    fftw_free(spec);
    free(K);
    free(Z);
    free(m);
    free(w);
    free(nn);
    free(fam);
    ema_mode_set_free(ms);
    return st;
}

/* Parameters in range can still overflow or cancel to a degenerate system (a stiffness of 1e308,
 * a mass of 1e-320): every frequency must come out finite and positive, every shape finite. */
static ema_status modes_finite(const ema_mode_set *ms, ema_error *err)
{
    for (size_t j = 0; j < ms->n_modes; j++) {
        const ema_mode *m = &ms->modes[j];
        int ok = isfinite(m->frequency_hz) && m->frequency_hz > 0 && isfinite(m->damping_ratio);
        for (size_t i = 0; ok && i < ms->n_dof; i++)
            ok = isfinite(creal(m->shape[i])) && isfinite(cimag(m->shape[i]));
        if (!ok)
            return ema_fail(err, EMA_ESINGULAR,
                            "tire modes: mode %zu (n = %d, %s) has frequency %g Hz or a non-finite "
                            "shape: the parameters make the system singular or overflow",
                            j + 1, m->n, m->family, m->frequency_hz);
    }
    return EMA_OK;
}

ema_status ema_tire_modes(const ema_tire_params *p, int n_segments, ema_tire_solver solver,
                          int max_wavenumber, ema_mode_set **out, ema_error *err)
{
    *out = NULL;
    ema_status st = ema_tire_params_check(p, err);
    if (st)
        return st;
    if ((int)solver < EMA_TIRE_SOLVER_DFT || (int)solver > EMA_TIRE_SOLVER_CONTINUOUS)
        return ema_fail(err, EMA_EINVAL, "solver = %d: expected dft, dense or continuous",
                        (int)solver);
    if (p->effect != EMA_TIRE_EFFECT_NONE)
        return ema_tire_effect_modes(p, n_segments, solver, max_wavenumber, out, err);
    if (n_segments < 3 || n_segments > ema_tire_max_segments(solver))
        return ema_fail(err, EMA_EINVAL, "n_segments = %d: expected 3..%d (%s path)", n_segments,
                        ema_tire_max_segments(solver), ema_tire_solver_name(solver));
    if (max_wavenumber < 0)
        max_wavenumber = n_segments / 2;
    if (max_wavenumber > n_segments / 2)
        return ema_fail(err, EMA_EINVAL,
                        "max_wavenumber = %d: expected <= n_segments / 2 = %d (n_segments = %d "
                        "is too small for the wavenumbers asked)", max_wavenumber,
                        n_segments / 2, n_segments);
    double n_modes = solver == EMA_TIRE_SOLVER_DENSE ? 2.0 * n_segments
                                                     : 4.0 * (max_wavenumber + 1);
    if (n_modes * 2.0 * n_segments * 16.0 > EMA_TIRE_MAX_SHAPE_BYTES)
        return ema_fail(err, EMA_EINVAL, "n_segments = %d with wavenumbers up to %d: the shapes "
                        "would take %.3g GB (limit %.3g GB): ask for fewer wavenumbers",
                        n_segments, max_wavenumber, n_modes * 2.0 * n_segments * 16.0 / 1e9,
                        EMA_TIRE_MAX_SHAPE_BYTES / 1e9);
    switch (solver) {
    case EMA_TIRE_SOLVER_DFT:
        st = analytic_modes(p, n_segments, max_wavenumber, 0, out, err);
        break;
    case EMA_TIRE_SOLVER_CONTINUOUS:
        st = analytic_modes(p, n_segments, max_wavenumber, 1, out, err);
        break;
    case EMA_TIRE_SOLVER_DENSE: {
        ema_tire_fd *fd;
        if ((st = ema_tire_fd_alloc(p, n_segments, &fd, err)))
            return st;
        st = ema_tire_fd_modes(fd, max_wavenumber, out, err);
        ema_tire_fd_free(fd);
        break;
    }
    default:
        return ema_fail(err, EMA_EINVAL, "solver = %d: expected dft, dense or continuous",
                        (int)solver);
    }
    if (st == EMA_OK && (st = modes_finite(*out, err))) {
        ema_mode_set_free(*out);
        *out = NULL;
    }
    return st;
}

/* ---- transfer functions ---- */

void ema_tire_frf_config_default(ema_tire_frf_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->f0_hz = 0.0;
    cfg->df_hz = 0.25;
    cfg->n_freq = 1601;
    cfg->type = EMA_FRF_ACCELERANCE;
    cfg->method = EMA_TIRE_FRF_MODAL;
}

static int angle_segment(double deg, int N)
{
    double x = deg / 360.0 * N;
    long s = lround(x) % N;
    if (s < 0)
        s += N;
    return (int)s;
}

/* Is fd exactly the uniform model ema_tire_fd_alloc() makes from its params? */
static int fd_is_uniform(const ema_tire_fd *fd)
{
    ema_tire_fd *u;
    if (ema_tire_fd_alloc(&fd->params, fd->n_segments, &u, NULL))
        return 0;
    int same = fabs(u->segment_length_m - fd->segment_length_m) <=
               1e-14 * fd->segment_length_m;
    const double *a[6] = {fd->tread_mass_kg, fd->sidewall_mass_kg, fd->bending_stiffness_n_m2,
                          fd->tension_n, fd->k1_n_per_m, fd->k2_n_per_m};
    const double *b[6] = {u->tread_mass_kg, u->sidewall_mass_kg, u->bending_stiffness_n_m2,
                          u->tension_n, u->k1_n_per_m, u->k2_n_per_m};
    for (int k = 0; k < 6 && same; k++)
        for (int i = 0; i < fd->n_segments && same; i++)
            same = fabs(a[k][i] - b[k][i]) <= 1e-13 * fabs(b[k][i]);
    ema_tire_fd_free(u);
    return same;
}

/* All 2N modes: by the DFT path when the model is uniform, else by the dense path. */
static ema_status all_modes(const ema_tire_fd *fd, ema_mode_set **ms, ema_error *err)
{
    if (fd->params.effect != EMA_TIRE_EFFECT_NONE)
        return ema_tire_effect_modes(&fd->params, fd->n_segments, EMA_TIRE_SOLVER_DFT, -1, ms,
                                     err);
    if (fd_is_uniform(fd))
        return ema_tire_modes(&fd->params, fd->n_segments, EMA_TIRE_SOLVER_DFT, -1, ms, err);
    return ema_tire_fd_modes(fd, -1, ms, err);
}

static double complex to_type(double complex x, double w, ema_frf_type type)
{
    switch (type) {
    case EMA_FRF_MOBILITY:
        return I * w * x;
    case EMA_FRF_RECEPTANCE:
        return x;
    case EMA_FRF_ACCELERANCE:
    default:
        return -w * w * x;
    }
}

static ema_status frf_check(const ema_tire_frf_config *c, ema_error *err)
{
    if (!c)
        return ema_fail(err, EMA_EINVAL, "FRF configuration: NULL");
    if (c->n_excite < 1 || !c->excite_deg)
        return ema_fail(err, EMA_EINVAL, "n_excite = %zu: expected >= 1 excitation angle",
                        c->n_excite);
    if (c->n_resp < 1 || !c->resp_deg)
        return ema_fail(err, EMA_EINVAL, "n_resp = %zu: expected >= 1 response angle",
                        c->n_resp);
    for (size_t i = 0; i < c->n_excite; i++)
        if (!isfinite(c->excite_deg[i]))
            return ema_fail(err, EMA_EINVAL, "excite_deg[%zu]: expected a finite angle", i);
    for (size_t i = 0; i < c->n_resp; i++)
        if (!isfinite(c->resp_deg[i]))
            return ema_fail(err, EMA_EINVAL, "resp_deg[%zu]: expected a finite angle", i);
    if (!isfinite(c->f0_hz) || c->f0_hz < 0)
        return ema_fail(err, EMA_EINVAL, "f0_hz = %g: expected >= 0", c->f0_hz);
    if (!isfinite(c->df_hz) || !(c->df_hz > 0))
        return ema_fail(err, EMA_EINVAL, "df_hz = %g: expected > 0", c->df_hz);
    if (c->n_freq < 1)
        return ema_fail(err, EMA_EINVAL, "n_freq = 0: expected >= 1");
    if ((int)c->type < 0 || (int)c->type > EMA_FRF_RECEPTANCE)
        return ema_fail(err, EMA_EINVAL, "type = %d: expected an FRF type", (int)c->type);
    if ((int)c->method < 0 || (int)c->method > EMA_TIRE_FRF_DIRECT)
        return ema_fail(err, EMA_EINVAL, "method = %d: expected modal or direct",
                        (int)c->method);
    return EMA_OK;
}

static ema_status frf_direct(const ema_tire_fd *fd, const ema_tire_frf_config *c,
                             const int *edof, const int *rdof, ema_frf_set *set, ema_error *err)
{
    int N = fd->n_segments;
    size_t n2 = 2 * (size_t)N, ne = c->n_excite;
    double *K = ema_calloc(n2 * n2, sizeof *K), *C = ema_calloc(n2 * n2, sizeof *C);
    double *m = ema_calloc(n2, sizeof *m);
    double complex *Zm = ema_calloc(n2 * n2, sizeof *Zm), *X = ema_calloc(n2 * ne, sizeof *X);
    lapack_int *ipiv = ema_calloc(n2, sizeof *ipiv);
    ema_mode_set *ms = NULL;
    ema_status st = EMA_OK;
    if (!K || !C || !m || !Zm || !X || !ipiv) {
        st = ema_fail(err, EMA_ENOMEM, "direct FRF solve of %zu DOF: out of memory", n2);
        goto done;
    }
    if ((st = ema_tire_fd_assemble(fd, K, n2, m, err)))
        goto done;
    const ema_tire_params *p = &fd->params;
    if (p->damping == EMA_TIRE_DAMPING_MODAL) {
        /* C = M Phi diag(2 zeta_r omega_r) Phi^T M */
        if ((st = all_modes(fd, &ms, err)))
            goto done;
        for (size_t r = 0; r < ms->n_modes; r++) {
            const ema_mode *md = &ms->modes[r];
            double g = 2.0 * md->damping_ratio * 2.0 * M_PI * md->frequency_hz;
            for (size_t j = 0; j < n2; j++) {
                double bj = g * m[j] * creal(md->shape[j]);
                for (size_t i = 0; i < n2; i++)
                    C[i + j * n2] += m[i] * creal(md->shape[i]) * bj;
            }
        }
    } else {
        double alpha = p->damping == EMA_TIRE_DAMPING_RAYLEIGH ? p->alpha_per_s : 0.0;
        for (size_t j = 0; j < n2; j++)
            for (size_t i = 0; i < n2; i++)
                C[i + j * n2] = p->beta_s * K[i + j * n2] + (i == j ? alpha * m[i] : 0.0);
    }
    for (size_t k = 0; k < c->n_freq; k++) {
        double w = 2.0 * M_PI * ema_frf_set_freq(set, k);
        for (size_t j = 0; j < n2; j++)
            for (size_t i = 0; i < n2; i++)
                Zm[i + j * n2] = K[i + j * n2] - (i == j ? w * w * m[i] : 0.0) +
                                 I * w * C[i + j * n2];
        memset(X, 0, n2 * ne * sizeof *X);
        for (size_t e = 0; e < ne; e++)
            X[(size_t)edof[e] + e * n2] = 1.0;
        lapack_int info = LAPACKE_zgesv(LAPACK_COL_MAJOR, (lapack_int)n2, (lapack_int)ne, Zm,
                                        (lapack_int)n2, ipiv, X, (lapack_int)n2);
        if (info < 0) {
            st = ema_fail(err, EMA_EINTERNAL, "zgesv: argument %d is invalid", (int)-info);
            goto done;
        }
        if (info > 0) {
            st = ema_fail(err, EMA_ESINGULAR,
                          "dynamic stiffness at %g Hz is singular (undamped resonance on a line)",
                          w / (2.0 * M_PI));
            goto done;
        }
        for (size_t e = 0; e < ne; e++)
            for (size_t r = 0; r < c->n_resp; r++)
                set->h[k + (e * c->n_resp + r) * c->n_freq] =
                    to_type(X[(size_t)rdof[r] + e * n2], w, c->type);
    }
done:
    free(K);
    free(C);
    free(m);
    free(Zm);
    free(X);
    free(ipiv);
    ema_mode_set_free(ms);
    return st;
}

static ema_status frf_modal(const ema_tire_fd *fd, const ema_tire_frf_config *c,
                            const int *edof, const int *rdof, ema_frf_set *set, ema_error *err)
{
    ema_mode_set *ms;
    ema_status st = all_modes(fd, &ms, err);
    if (st)
        return st;
    for (size_t e = 0; e < c->n_excite; e++)
        for (size_t r = 0; r < c->n_resp; r++) {
            double complex *h = set->h + (e * c->n_resp + r) * c->n_freq;
            for (size_t k = 0; k < c->n_freq; k++) {
                double w = 2.0 * M_PI * ema_frf_set_freq(set, k);
                double complex x = 0.0;
                for (size_t q = 0; q < ms->n_modes; q++) {
                    const ema_mode *md = &ms->modes[q];
                    double wr = 2.0 * M_PI * md->frequency_hz;
                    double num = creal(md->shape[rdof[r]]) * creal(md->shape[edof[e]]);
                    x += num / (wr * wr - w * w + 2.0 * I * md->damping_ratio * wr * w);
                }
                h[k] = to_type(x, w, c->type);
            }
        }
    ema_mode_set_free(ms);
    return EMA_OK;
}

ema_status ema_tire_frf(const ema_tire_fd *fd, const ema_tire_frf_config *cfg, ema_frf_set **out,
                        ema_error *err)
{
    *out = NULL;
    ema_status st = ema_tire_fd_check(fd, err);
    if (st || (st = frf_check(cfg, err)))
        return st;
    if (fd->params.effect != EMA_TIRE_EFFECT_NONE && cfg->method == EMA_TIRE_FRF_DIRECT)
        return ema_fail(err, EMA_EINVAL, "the direct solve covers the paper's model only: use "
                        "modal superposition with effect %s",
                        ema_tire_effect_name(fd->params.effect));
    int N = fd->n_segments;
    /* the direct solve and non-uniform models assemble 2N x 2N matrices; modal superposition
     * of a uniform model holds all 2N shapes */
    int dense = cfg->method == EMA_TIRE_FRF_DIRECT || !ema_tire_effect_symmetric(fd->params.effect) ||
                (fd->params.effect == EMA_TIRE_EFFECT_NONE && !fd_is_uniform(fd));
    if (dense && N > EMA_TIRE_MAX_SEGMENTS)
        return ema_fail(err, EMA_EINVAL, "n_segments = %d: expected <= %d for FRFs by the %s", N,
                        EMA_TIRE_MAX_SEGMENTS, cfg->method == EMA_TIRE_FRF_DIRECT
                                                   ? "direct solve"
                                                   : "dense path of a non-uniform model");
    if (!dense && 4.0 * N * (double)N * 16.0 > EMA_TIRE_MAX_SHAPE_BYTES)
        return ema_fail(err, EMA_EINVAL, "n_segments = %d: the 2N modes' shapes would take "
                        "%.3g GB (limit %.3g GB)", N, 4.0 * N * (double)N * 16.0 / 1e9,
                        EMA_TIRE_MAX_SHAPE_BYTES / 1e9);
    size_t ne = cfg->n_excite, nr = cfg->n_resp;
    if (ne > SIZE_MAX / nr)
        return ema_fail(err, EMA_EINVAL, "%zu x %zu FRFs: too many", ne, nr);
    int *edof = ema_calloc(ne, sizeof *edof), *rdof = ema_calloc(nr, sizeof *rdof);
    ema_point *pts = ema_calloc(ne + nr, sizeof *pts);
    ema_frf_set *set = NULL;
    if (!edof || !rdof || !pts) {
        st = ema_fail(err, EMA_ENOMEM, "tire FRFs: out of memory");
        goto done;
    }
    size_t np = 0;
    for (size_t i = 0; i < ne + nr; i++) {
        int resp = i >= ne;
        size_t j = resp ? i - ne : i;
        int seg = angle_segment(resp ? cfg->resp_deg[j] : cfg->excite_deg[j], N);
        int side = resp && cfg->resp_sidewall && cfg->resp_sidewall[j];
        int dof = seg + (side ? N : 0);
        if (resp)
            rdof[j] = dof;
        else
            edof[j] = dof;
        int node = (side ? ema_tire_sidewall_node0(N) : EMA_TIRE_TREAD_NODE0) + seg;
        int seen = 0;
        for (size_t q = 0; q < np; q++)
            seen |= pts[q].node == node;
        if (!seen) {
            ema_point *pt = &pts[np++];
            pt->node = node;
            snprintf(pt->label, sizeof pt->label, "%c%d", side ? 'S' : 'T', seg);
            ema_strlcpy(pt->part, side ? "sidewall" : "tread", sizeof pt->part);
            pt->angle_deg = 360.0 * seg / N;
            pt->direction = EMA_DIR_RADIAL;
        }
    }
    if ((st = ema_frf_set_alloc(&set, cfg->n_freq, ne * nr, 0, err)))
        goto done;
    set->f0_hz = cfg->f0_hz;
    set->df_hz = cfg->df_hz;
    set->type = cfg->type;
    for (size_t e = 0; e < ne; e++)
        for (size_t r = 0; r < nr; r++) {
            size_t q = e * nr + r;
            set->ref_node[q] = EMA_TIRE_TREAD_NODE0 + edof[e];
            set->ref_dir[q] = EMA_DIR_RADIAL;
            set->resp_node[q] = rdof[r] >= N ? ema_tire_sidewall_node0(N) + rdof[r] - N
                                             : EMA_TIRE_TREAD_NODE0 + rdof[r];
            set->resp_dir[q] = EMA_DIR_RADIAL;
        }
    if ((st = ema_frf_set_set_points(set, pts, np, err)))
        goto done;
    st = cfg->method == EMA_TIRE_FRF_DIRECT ? frf_direct(fd, cfg, edof, rdof, set, err)
                                            : frf_modal(fd, cfg, edof, rdof, set, err);
    if (st == EMA_OK) {
        *out = set;
        set = NULL;
    }
done:
    free(edof);
    free(rdof);
    free(pts);
    ema_frf_set_free(set);
    return st;
}
