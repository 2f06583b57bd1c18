/* Extensions of the in-plane tire model (docs/tire-model.md, "Extensions"), solver layer: the
 * per-harmonic problems (continuous and FD symbols), the general dense finite-difference
 * assembly, and the mode sets of the extended models. Parameters, ranges and the ema-tire-1
 * object of the effects are in tire.c. */
#include <limits.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <lapacke.h>

#include "ema/tire_effects.h"
#include "internal.h"
#include "tire_private.h"

static const char *const family_names[2] = {"same-direction", "opposite-direction"};

/* ---- DOF layout ---- */

typedef struct {
    int N;
    int J;      /* chain masses */
    int c;      /* chain mass seen by the sidewall accelerometer */
    int extra;  /* 0 none, 1 psi (Timoshenko), 2 u (tangential) */
    int rim;    /* rim translations X, Y */
    size_t n_dof;
} layout;

static void get_layout(const ema_tire_params *p, int N, layout *L)
{
    L->N = N;
    L->J = p->effect == EMA_TIRE_EFFECT_SIDEWALL_DISTRIBUTED_MASS ? p->sidewall_chain_masses : 1;
    L->c = (L->J - 1) / 2;
    L->extra = p->effect == EMA_TIRE_EFFECT_TREAD_ROTARY_INERTIA ? 1
               : p->effect == EMA_TIRE_EFFECT_TANGENTIAL       ? 2
                                                                : 0;
    L->rim = p->effect == EMA_TIRE_EFFECT_RIM_FLEXIBILITY;
    L->n_dof = (size_t)N * (size_t)(1 + (L->extra ? 1 : 0) + L->J) + (L->rim ? 2 : 0);
}

size_t ema_tire_effect_n_dof(const ema_tire_params *p, int n_segments)
{
    layout L;
    get_layout(p, n_segments, &L);
    return L.n_dof;
}

/* chain spring stiffnesses per unit length: k1 split into c + 1 springs above the middle mass,
 * k2 into J - c below it (J = 1: k1 and k2) */
static void chain_springs(const ema_tire_params *p, const layout *L, double *ka, double *kb)
{
    *ka = p->k1_n_per_m2 * (double)(L->c + 1);
    *kb = p->k2_n_per_m2 * (double)(L->J - L->c);
}

/* chain mass j per unit length */
static double chain_mass(const ema_tire_params *p, const layout *L, int j)
{
    if (L->J == 1)
        return p->sidewall_mass_kg_per_m;
    double mu = p->sidewall_mass_spread, ms = p->sidewall_mass_kg_per_m;
    return mu * ms / L->J + (j == L->c ? (1.0 - mu) * ms : 0.0);
}

/* ---- small symmetric eigenproblems (cyclic Jacobi) ---- */

#define HMAX 20

/* Eigenvalues w (ascending) and orthonormal eigenvectors V (columns, d x d) of the symmetric A
 * (d x d, column-major, destroyed). */
static void jacobi(double *A, int d, double *w, double *V)
{
    for (int i = 0; i < d; i++)
        for (int j = 0; j < d; j++)
            V[i + j * d] = i == j ? 1.0 : 0.0;
    for (int sweep = 0; sweep < 100; sweep++) {
        double off = 0.0, diag = 0.0;
        for (int j = 0; j < d; j++)
            for (int i = 0; i < d; i++)
                if (i != j)
                    off += A[i + j * d] * A[i + j * d];
                else
                    diag += A[i + j * d] * A[i + j * d];
        if (off <= 1e-30 * diag)
            break;
        for (int pp = 0; pp < d - 1; pp++)
            for (int qq = pp + 1; qq < d; qq++) {
                double apq = A[pp + qq * d];
                if (apq == 0.0)
                    continue;
                double app = A[pp + pp * d], aqq = A[qq + qq * d];
                double theta = (aqq - app) / (2.0 * apq);
                double t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
                double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
                for (int k = 0; k < d; k++) { /* columns pp, qq */
                    double akp = A[k + pp * d], akq = A[k + qq * d];
                    A[k + pp * d] = c * akp - s * akq;
                    A[k + qq * d] = s * akp + c * akq;
                }
                for (int k = 0; k < d; k++) { /* rows pp, qq */
                    double apk = A[pp + k * d], aqk = A[qq + k * d];
                    A[pp + k * d] = c * apk - s * aqk;
                    A[qq + k * d] = s * apk + c * aqk;
                }
                for (int k = 0; k < d; k++) {
                    double vkp = V[k + pp * d], vkq = V[k + qq * d];
                    V[k + pp * d] = c * vkp - s * vkq;
                    V[k + qq * d] = s * vkp + c * vkq;
                }
            }
    }
    for (int i = 0; i < d; i++)
        w[i] = A[i + i * d];
    for (int i = 0; i < d; i++) { /* selection sort, ascending */
        int best = i;
        for (int j = i + 1; j < d; j++)
            if (w[j] < w[best])
                best = j;
        if (best != i) {
            double t = w[i];
            w[i] = w[best];
            w[best] = t;
            for (int k = 0; k < d; k++) {
                t = V[k + i * d];
                V[k + i * d] = V[k + best * d];
                V[k + best * d] = t;
            }
        }
    }
}

/* ---- per-harmonic problem ----
 * Per unit length, amplitudes x = (W, [Psi or U], V_0..V_{J-1}, [X]) of the pattern
 * w = W cos(n theta), psi / u = -Psi sin(n theta') (theta' the link midpoints), v_j = V_j
 * cos(n theta), rim X (n = 1) and the sin(n theta) member alike: x^T K x and x^T diag(M) x are
 * the strain and kinetic energies divided by (1/2) ds S, S = sum_i cos^2(n theta_i). q is the
 * symbol of d/ds: n / R (continuous) or 2 sin(pi n / N) / ds (finite differences). */
typedef struct {
    int d, iw, ie, iv0, ic, ix;
    double K[HMAX * HMAX];
    double M[HMAX];
} harm;

static void hadd(harm *h, int a, int b, double v)
{
    h->K[a + b * h->d] += v;
}

static void hspring(harm *h, int a, int b, double k) /* k (x_a - x_b)^2, b < 0: ground */
{
    hadd(h, a, a, k);
    if (b >= 0) {
        hadd(h, b, b, k);
        hadd(h, a, b, -k);
        hadd(h, b, a, -k);
    }
}

static void harm_build(const ema_tire_params *p, const layout *L, double q, int with_extra,
                       int with_rim, harm *h)
{
    memset(h, 0, sizeof *h);
    int d = 0;
    h->iw = d++;
    h->ie = (L->extra && with_extra) ? d++ : -1;
    h->iv0 = d;
    d += L->J;
    h->ic = h->iv0 + L->c;
    h->ix = with_rim ? d++ : -1;
    h->d = d;
    double R = p->belt_radius_m, q2 = q * q;
    double EI = p->bending_stiffness_n_m2, T = p->tension_n;
    int w = h->iw;
    hadd(h, w, w, T * q2);
    h->M[w] = p->tread_mass_kg_per_m;
    if (L->extra == 1 && h->ie >= 0) { /* Timoshenko: EI q^2 Psi^2 + kGA (q W - Psi)^2 */
        int e = h->ie;
        double G = p->tread_shear_stiffness_n;
        hadd(h, e, e, EI * q2 + G);
        hadd(h, w, w, G * q2);
        hadd(h, w, e, -G * q);
        hadd(h, e, w, -G * q);
        double rg = p->tread_gyration_radius_m;
        h->M[e] = p->tread_mass_kg_per_m * rg * rg;
    } else if (L->extra == 1) {
        /* n = 0: no section rotation in the pattern, no bending */
    } else {
        hadd(h, w, w, EI * q2 * q2);
    }
    if (L->extra == 2) { /* EA (W / R - q U)^2 + k_t U^2 */
        double EA = p->membrane_stiffness_n;
        hadd(h, w, w, EA / (R * R));
        if (h->ie >= 0) {
            int e = h->ie;
            hadd(h, e, e, EA * q2 + p->tangential_stiffness_n_per_m2);
            hadd(h, w, e, -EA * q / R);
            hadd(h, e, w, -EA * q / R);
            h->M[e] = p->tread_mass_kg_per_m;
        }
    }
    double ka, kb;
    chain_springs(p, L, &ka, &kb);
    hspring(h, w, h->iv0, ka);
    for (int j = 0; j + 1 < L->J; j++)
        hspring(h, h->iv0 + j, h->iv0 + j + 1, j < L->c ? ka : kb);
    hspring(h, h->iv0 + L->J - 1, h->ix, kb);
    for (int j = 0; j < L->J; j++) {
        h->M[h->iv0 + j] = chain_mass(p, L, j);
        if (p->effect == EMA_TIRE_EFFECT_SIDEWALL_SHEAR)
            hadd(h, h->iv0 + j, h->iv0 + j, p->sidewall_shear_n * q2);
    }
    if (h->ix >= 0) { /* n = 1 only: ds S = pi R */
        hadd(h, h->ix, h->ix, p->hub_stiffness_n_per_m / (M_PI * R));
        h->M[h->ix] = p->rim_mass_kg / (M_PI * R);
    }
}

/* Solve h: lam[k] (rad^2/s^2, ascending) and phi (d x d columns, phi^T M phi = 1). */
static void harm_solve(const harm *h, double *lam, double *phi)
{
    int d = h->d;
    double A[HMAX * HMAX], V[HMAX * HMAX];
    for (int j = 0; j < d; j++)
        for (int i = 0; i < d; i++)
            A[i + j * d] = h->K[i + j * d] / sqrt(h->M[i] * h->M[j]);
    jacobi(A, d, lam, V);
    for (int k = 0; k < d; k++)
        for (int i = 0; i < d; i++)
            phi[i + k * d] = V[i + k * d] / sqrt(h->M[i]);
}

/* The mode of family fam (0 same, 1 opposite) among the solutions of h, or -1. */
static int pick_family(const harm *h, const double *phi, int fam)
{
    int d = h->d, fallback = -1;
    for (int k = 0; k < d; k++) {
        double a = phi[h->iw + k * d], b = phi[h->ic + k * d];
        if (fam == 0 ? !(a * b > 0) : !(a * b < 0))
            continue;
        double share = h->M[h->iw] * a * a; /* of phi^T M phi = 1 */
        for (int j = h->iv0; j <= h->ic + (h->ic - h->iv0); j++)
            share += h->M[j] * phi[j + k * d] * phi[j + k * d];
        if (share >= 0.5)
            return k;
        if (fallback < 0)
            fallback = k;
    }
    return fallback;
}

static double sym_q(const ema_tire_params *p, int N, int n)
{
    if (N <= 0)
        return (double)n / p->belt_radius_m;
    double ds = 2.0 * M_PI * p->belt_radius_m / N;
    return 2.0 * sin(M_PI * (double)n / N) / ds;
}

static double l_hz(double l)
{
    return sqrt(fmax(l, 0.0)) / (2.0 * M_PI);
}

/* First-order mass perturbation of the doublet n by m_t a cos(k (theta - theta0)) over ng points:
 * the 2 x 2 matrix of sum_i cos(k (th_i - theta0)) x_i y_i / sum_i cos^2(n th_i) for the trial
 * patterns x, y = cos(n th), sin(n th), and its eigenvalues d[0] (the member with the larger
 * amplitude at 0 degrees, "cos") and d[1]. */
static void mass_weights(int k, int n, int ng, double theta0, double d[2])
{
    double cc = 0.0, ss = 0.0, cs = 0.0, den = 0.0;
    for (int i = 0; i < ng; i++) {
        double th = 2.0 * M_PI * i / ng, w = cos(k * (th - theta0));
        double c = cos(n * th), s = sin(n * th);
        cc += w * c * c;
        ss += w * s * s;
        cs += w * c * s;
        den += c * c;
    }
    cc /= den, ss /= den, cs /= den;
    double mean = 0.5 * (cc + ss), rad = hypot(0.5 * (cc - ss), cs);
    double l1 = mean + rad, l2 = mean - rad;
    /* eigenvector of l1: (cs, l1 - cc) or (l1 - ss, cs); its cos share decides which is "cos" */
    double vx = l1 - ss, vy = cs;
    if (fabs(vx) + fabs(vy) < 1e-300)
        vx = 1.0, vy = 0.0;
    int l1_cos = vx * vx >= vy * vy;
    d[0] = l1_cos ? l1 : l2;
    d[1] = l1_cos ? l2 : l1;
}

/* ---- the sensor mass: a rank-one change of the mass matrix ----
 * A point mass m_a on the tread at theta = 0 leaves the sin(n theta) members (a node at 0) as they
 * are and couples every cos member and n = 0 of both families into one even problem. Over the
 * mass-normalised modes phi_k of the uniform tire (eigenvalues lambda_k, phi_k(0)^2 = r_k) its
 * eigenvalues mu are the roots of the secular equation
 *     G(mu) = sum_k r_k / (lambda_k - mu) = 1 / (m_a mu),
 * G the point receptance at 0. G increases from -inf to +inf between consecutive poles and
 * 1 / (m_a mu) decreases, so each interval (lambda_{j-1}, lambda_j) holds exactly one root
 * (interlacing), and the mode that continues lambda_j as m_a grows from 0 is that root. The FD
 * model's sum is finite (n = 0..N/2) and exact. Above SENSOR_N_POLES harmonics the poles are far
 * above the band (tread) or have residues that fall as n^-8 (sidewall), and only the first two
 * terms of their sum in powers of mu are kept, sum r_k / lambda_k (1 + mu / lambda_k) = ([K_n^-1]
 * + mu [K_n^-1 M K_n^-1])_ww / (ds S): exactly, n by n, up to N/2 (FD) or SENSOR_N_STATIC, then
 * (continuous) the integral of the static term's asymptotic law. */

#define SENSOR_N_POLES 256
#define SENSOR_N_STATIC 2048

typedef struct {
    double lam; /* rad^2/s^2 */
    double r;   /* phi(0)^2, 1/kg */
    int n, k;   /* harmonic and its solution index */
} spole;

typedef struct {
    spole *pole;
    size_t count;
    double g_static; /* static flexibility of the harmonics above the explicit poles, m/N */
    double g_mass;   /* their next term in mu, sum r_k / lambda_k^2, m/N s^-2 */
} sensor_spectrum;

/* int_x^inf du / (A u^4 + B u^2), A, B >= 0 (the sum over n > x - 1/2 of the far harmonics'
 * flexibility, whose k1 k2 / (k1 + k2) is below 1e-5 of the rest there); 0 when A = B = 0 (a
 * tread without bending stiffness and tension: the sum diverges and is cut at n_end). */
static double tail_integral(double A, double B, double x)
{
    if (!(A > 0.0))
        return B > 0.0 ? 1.0 / (B * x) : 0.0;
    double y2 = A * x * x / B; /* (1/B)(1/x - sqrt(A/B) atan(1 / y)), y = x sqrt(A/B) */
    if (!(B > 0.0) || y2 > 16.0) { /* the series of atan(1/y) / y: no cancellation */
        double s = 0.0, t = 1.0;
        for (int k = 1; k <= 12; k++) {
            t /= -y2;
            s -= t / (2 * k + 1);
        }
        return B > 0.0 ? s / (B * x) : 1.0 / (3.0 * A * x * x * x);
    }
    double y = sqrt(y2);
    return (1.0 - atan(1.0 / y) * y) / (B * x);
}

/* The even spectrum of p's symmetric model (the effect off: the tread on one sidewall mass,
 * the 2 x 2 problem of harm_build() in closed form, solution k = 0 the lower) and its far static
 * flexibility. */
static ema_status sensor_spectrum_build(const ema_tire_params *p, int N, sensor_spectrum *s,
                                        ema_error *err)
{
    int n_top = N > 0 ? N / 2 : INT_MAX;
    int n_poles = n_top < SENSOR_N_POLES ? n_top : SENSOR_N_POLES;
    double R = p->belt_radius_m, EI = p->bending_stiffness_n_m2, T = p->tension_n;
    double k1 = p->k1_n_per_m2, c = k1 + p->k2_n_per_m2;
    double mt = p->tread_mass_kg_per_m, ms = p->sidewall_mass_kg_per_m;
    s->pole = ema_calloc(2 * (size_t)(n_poles + 1), sizeof *s->pole);
    s->count = 0;
    s->g_static = s->g_mass = 0.0;
    if (!s->pole)
        return ema_fail(err, EMA_ENOMEM, "sensor mass: out of memory");
    for (int n = 0; n <= n_poles; n++) {
        double q = sym_q(p, N, n), q2 = q * q;
        double a = EI * q2 * q2 + T * q2 + k1; /* K = [a, -k1; -k1, c], M = diag(mt, ms) */
        double tr = a * ms + c * mt, det = a * c - k1 * k1;
        double disc = sqrt((a * ms - c * mt) * (a * ms - c * mt) + 4.0 * k1 * k1 * mt * ms);
        double lam[2] = {2.0 * det / (tr + disc), (tr + disc) / (2.0 * mt * ms)};
        int whole = n == 0 || (N > 0 && 2 * n == N);
        double dsS = (whole ? 2.0 : 1.0) * M_PI * R; /* phi(0)^2 = W^2 / (ds S) */
        for (int k = 0; k < 2; k++) {
            double d1 = c - lam[k] * ms, d2 = a - lam[k] * mt, W2; /* V / W = k1 / d1 = d2 / k1 */
            if (fabs(d1) >= fabs(d2)) {
                double v = k1 / d1;
                W2 = 1.0 / (mt + ms * v * v);
            } else {
                double w = k1 / d2;
                W2 = w * w / (mt * w * w + ms);
            }
            s->pole[s->count++] = (spole){lam[k], W2 / dsS, n, k};
        }
    }
    /* sum_k r_k / lambda_k = [K^-1]_ww and sum_k r_k / lambda_k^2 = [K^-1 M K^-1]_ww per
     * harmonic, K^-1 e_w = (c, k1) / det */
    int n_end = N > 0 ? n_top : SENSOR_N_STATIC; /* FD: every harmonic */
    for (int n = n_poles + 1; n <= n_end; n++) {
        double q = sym_q(p, N, n), q2 = q * q;
        double det = (EI * q2 * q2 + T * q2 + k1) * c - k1 * k1;
        int whole = N > 0 && 2 * n == N;
        double w = 1.0 / ((whole ? 2.0 : 1.0) * M_PI * R);
        s->g_static += w * c / det;
        s->g_mass += w * (mt * c * c + ms * k1 * k1) / (det * det);
    }
    if (N <= 0) /* the continuous model's harmonics above n_end */
        s->g_static += tail_integral(EI / (R * R * R * R), T / (R * R), n_end + 0.5) / (M_PI * R);
    return EMA_OK;
}

/* pole a is below pole b in the order of the spectrum (ties by n, then k) */
static int spole_below(const spole *a, const spole *b)
{
    if (a->lam != b->lam)
        return a->lam < b->lam;
    return a->n != b->n ? a->n < b->n : a->k < b->k;
}

/* The root of the secular equation that continues pole j. */
static double sensor_root(const sensor_spectrum *s, size_t j, double ma)
{
    const spole *pj = &s->pole[j];
    double P = pj->lam, r0 = pj->r, lo = 0.0;
    for (size_t k = 0; k < s->count; k++) /* the next pole below */
        if (k != j && spole_below(&s->pole[k], pj) && s->pole[k].lam > lo)
            lo = s->pole[k].lam;
    double width = P - lo;
    if (!(r0 > 0.0) || !(width > 0.0))
        return P; /* a node at 0, or a second pole at the same frequency */
    /* F(t) = r0 / t + rest(t), rest = sum_{k != j} r_k / (lambda_k - P + t) + g_static
     * + g_mass mu - 1 / (m_a mu), mu = P - t, t in (0, width): F decreases from +inf to -inf. Each step
     * solves r0 / t' + rest(t) + rest'(t) (t' - t) = 0 (the pole kept exact), inside the bracket
     * [a, b] of the sign changes, or bisects. */
    double a = 0.0, b = width;
    double t = P * ma * r0 / (1.0 + ma * r0); /* first order */
    if (!(t > a && t < b))
        t = 0.5 * (a + b);
    for (int it = 0; it < 100; it++) {
        double g = s->g_static + s->g_mass * (P - t) - 1.0 / (ma * (P - t));
        double g1 = -s->g_mass - 1.0 / (ma * (P - t) * (P - t));
        for (size_t k = 0; k < s->count; k++) {
            if (k == j)
                continue;
            double inv = 1.0 / (s->pole[k].lam - P + t), ri = s->pole[k].r * inv;
            g += ri;
            g1 -= ri * inv;
        }
        double F = r0 / t + g;
        if (F > 0.0)
            a = t;
        else if (F < 0.0)
            b = t;
        else
            break;
        double B = g - g1 * t, disc = B * B - 4.0 * g1 * r0, den = -B + sqrt(fmax(disc, 0.0));
        double tn = den > 0.0 ? 2.0 * r0 / den : -1.0;
        if (!(tn > a && tn < b))
            tn = 0.5 * (a + b);
        int done = fabs(tn - t) <= 1e-14 * P || b - a <= 1e-14 * P; /* mu to 1e-14 */
        t = tn;
        if (done)
            break;
    }
    return P - t;
}

static ema_status harmonic_check(const ema_tire_params *p, int n_segments, int n, ema_error *err)
{
    ema_status st = ema_tire_params_check(p, err);
    if (st)
        return st;
    if (n < 0 || n > EMA_TIRE_MAX_N || (n_segments > 0 && (n_segments < 3 ||
                                                           n > n_segments / 2)))
        return ema_fail(err, EMA_EINVAL, "wavenumber n = %d: expected 0..%d", n,
                        n_segments > 0 ? n_segments / 2 : EMA_TIRE_MAX_N);
    return EMA_OK;
}

/* ema_tire_effect_harmonic() of a checked n; s: the sensor mass's spectrum (NULL otherwise) */
static ema_status harmonic_one(const ema_tire_params *p, int n_segments, int n,
                               const sensor_spectrum *s, double f_cos_hz[2], double f_sin_hz[2],
                               ema_error *err)
{
    layout L;
    get_layout(p, n_segments > 0 ? n_segments : 2 * EMA_TIRE_MAX_N + 2, &L);
    harm h;
    harm_build(p, &L, sym_q(p, n_segments, n), n > 0, L.rim && n == 1, &h);
    double lam[HMAX], phi[HMAX * HMAX];
    harm_solve(&h, lam, phi);
    int d = h.d;
    for (int f = 0; f < 2; f++) {
        int k = pick_family(&h, phi, f);
        if (k < 0)
            return ema_fail(err, EMA_EINVAL, "wavenumber %d: no %s mode", n, family_names[f]);
        double l = lam[k], W = phi[h.iw + k * d];
        double dc = 0.0, dsn = 0.0;
        int whole = n == 0 || (n_segments > 0 && 2 * n == n_segments);
        if (s) { /* exact: the root of the secular equation that continues this pole */
            size_t j = 0;
            while (j < s->count && !(s->pole[j].n == n && s->pole[j].k == k))
                j++;
            if (j == s->count)
                return ema_fail(err, EMA_EINTERNAL, "sensor mass: wavenumber %d: pole not found",
                                n);
            f_cos_hz[f] = l_hz(sensor_root(s, j, p->sensor_mass_kg));
            f_sin_hz[f] = whole ? f_cos_hz[f] : l_hz(l);
            continue;
        }
        if (p->effect == EMA_TIRE_EFFECT_NONUNIFORMITY) {
            int k2 = p->nonuniformity_order;
            int ng = n_segments > 0 ? n_segments : 4 * (k2 + 2 * n) + 8;
            double a = p->nonuniformity_amplitude * p->tread_mass_kg_per_m * W * W, d[2];
            mass_weights(k2, n, ng, p->nonuniformity_angle_deg * (M_PI / 180.0), d);
            dc = a * d[0];
            dsn = whole ? dc : a * d[1];
        }
        f_cos_hz[f] = l_hz(l / (1.0 + dc));
        f_sin_hz[f] = l_hz(l / (1.0 + (whole ? dc : dsn)));
    }
    return EMA_OK;
}

ema_status ema_tire_effect_harmonic(const ema_tire_params *p, int n_segments, int n,
                                    double f_cos_hz[2], double f_sin_hz[2], ema_error *err)
{
    return ema_tire_effect_harmonics(p, n_segments, n, n, (double(*)[2])f_cos_hz,
                                     (double(*)[2])f_sin_hz, err);
}

ema_status ema_tire_effect_harmonics(const ema_tire_params *p, int n_segments, int n_lo,
                                     int n_hi, double (*f_cos_hz)[2], double (*f_sin_hz)[2],
                                     ema_error *err)
{
    if (n_lo > n_hi)
        return ema_fail(err, EMA_EINVAL, "wavenumbers %d..%d: expected an ascending range", n_lo,
                        n_hi);
    for (int n = n_lo; n <= n_hi; n += n_hi > n_lo ? n_hi - n_lo : 1) {
        ema_status st = harmonic_check(p, n_segments, n, err);
        if (st)
            return st;
    }
    sensor_spectrum s = {0}, *sp = NULL;
    if (p->effect == EMA_TIRE_EFFECT_SENSOR_MASS) {
        ema_status st = sensor_spectrum_build(p, n_segments, &s, err);
        if (st)
            return st;
        sp = &s;
    }
    ema_status st = EMA_OK;
    for (int n = n_lo; n <= n_hi && !st; n++)
        st = harmonic_one(p, n_segments, n, sp, f_cos_hz[n - n_lo], f_sin_hz[n - n_lo], err);
    free(s.pole);
    return st;
}

/* ---- dense assembly ---- */

typedef struct {
    double *K;
    size_t ld;
} kmat;

static void kadd(kmat *k, size_t a, size_t b, double v)
{
    k->K[a + b * k->ld] += v;
}

/* coef * (sum_j c_j x_{i_j})^2 */
static void kform(kmat *k, const size_t *idx, const double *c, int n, double coef)
{
    for (int a = 0; a < n; a++)
        for (int b = 0; b < n; b++)
            kadd(k, idx[a], idx[b], coef * c[a] * c[b]);
}

ema_status ema_tire_effect_assemble(const ema_tire_params *p, int N, double *K, size_t ld,
                                    double *m, ema_error *err)
{
    ema_status st = ema_tire_params_check(p, err);
    if (st)
        return st;
    if (N < 3)
        return ema_fail(err, EMA_EINVAL, "n_segments = %d: expected >= 3", N);
    layout L;
    get_layout(p, N, &L);
    size_t nd = L.n_dof, NN = (size_t)N;
    if (ld < nd)
        return ema_fail(err, EMA_EINVAL, "leading dimension %zu: expected >= %zu", ld, nd);
    for (size_t j = 0; j < nd; j++)
        memset(K + j * ld, 0, nd * sizeof *K);
    memset(m, 0, nd * sizeof *m);
    kmat km = {K, ld};
    double R = p->belt_radius_m, ds = 2.0 * M_PI * R / N;
    double EI = p->bending_stiffness_n_m2, T = p->tension_n, mt = p->tread_mass_kg_per_m;
    size_t e0 = NN, v0 = NN * (size_t)(1 + (L.extra ? 1 : 0)), X = v0 + NN * (size_t)L.J;
    double ka, kb;
    chain_springs(p, &L, &ka, &kb);
    for (int i = 0; i < N; i++) {
        size_t im = (size_t)((i + N - 1) % N), ii = (size_t)i, ip = (size_t)((i + 1) % N);
        double th = 2.0 * M_PI * i / N;
        if (L.extra == 1) {
            /* curvature (psi_i - psi_{i-1}) / ds at node i; shear on link i */
            size_t ib[2] = {e0 + im, e0 + ii};
            double cb[2] = {-1.0, 1.0};
            kform(&km, ib, cb, 2, EI / ds);
            size_t is[3] = {ii, ip, e0 + ii};
            double cs[3] = {-1.0 / ds, 1.0 / ds, -1.0};
            kform(&km, is, cs, 3, p->tread_shear_stiffness_n * ds);
            m[e0 + ii] = mt * p->tread_gyration_radius_m * p->tread_gyration_radius_m * ds;
        } else {
            size_t ib[3] = {im, ii, ip};
            double cb[3] = {1.0, -2.0, 1.0};
            kform(&km, ib, cb, 3, EI / (ds * ds * ds));
        }
        size_t it[2] = {ii, ip};
        double ct[2] = {-1.0, 1.0};
        kform(&km, it, ct, 2, T / ds);
        if (L.extra == 2) {
            /* strain (u_i - u_{i-1}) / ds + w_i / R at node i */
            size_t iu[3] = {e0 + im, e0 + ii, ii};
            double cu[3] = {-1.0 / ds, 1.0 / ds, 1.0 / R};
            kform(&km, iu, cu, 3, p->membrane_stiffness_n * ds);
            kadd(&km, e0 + ii, e0 + ii, p->tangential_stiffness_n_per_m2 * ds);
            m[e0 + ii] = mt * ds;
        }
        /* chain: tread - v_0 - ... - v_{J-1} - rim */
        size_t a[2] = {ii, v0 + ii};
        kform(&km, a, ct, 2, ka * ds);
        for (int j = 0; j + 1 < L.J; j++) {
            size_t b[2] = {v0 + (size_t)j * NN + ii, v0 + (size_t)(j + 1) * NN + ii};
            kform(&km, b, ct, 2, (j < L.c ? ka : kb) * ds);
        }
        size_t vl = v0 + (size_t)(L.J - 1) * NN + ii;
        if (L.rim) {
            size_t ir[3] = {vl, X, X + 1};
            double cr[3] = {1.0, -cos(th), -sin(th)};
            kform(&km, ir, cr, 3, kb * ds);
        } else {
            kadd(&km, vl, vl, kb * ds);
        }
        for (int j = 0; j < L.J; j++) {
            size_t vj = v0 + (size_t)j * NN;
            if (p->effect == EMA_TIRE_EFFECT_SIDEWALL_SHEAR) {
                size_t sh[2] = {vj + ii, vj + ip};
                kform(&km, sh, ct, 2, p->sidewall_shear_n / ds);
            }
            m[vj + ii] = chain_mass(p, &L, j) * ds;
        }
        double mti = mt * ds;
        if (p->effect == EMA_TIRE_EFFECT_NONUNIFORMITY)
            mti *= 1.0 + p->nonuniformity_amplitude *
                             cos(p->nonuniformity_order *
                                 (th - p->nonuniformity_angle_deg * (M_PI / 180.0)));
        m[ii] = mti;
    }
    if (p->effect == EMA_TIRE_EFFECT_SENSOR_MASS) {
        m[0] += p->sensor_mass_kg; /* tread only: see docs/tire-model.md */
    }
    if (L.rim) {
        kadd(&km, X, X, p->hub_stiffness_n_per_m);
        kadd(&km, X + 1, X + 1, p->hub_stiffness_n_per_m);
        m[X] = m[X + 1] = p->rim_mass_kg;
    }
    return EMA_OK;
}

/* ---- mode sets ---- */

ema_status ema_tire_mode_set_new(int N, int rim, size_t n_modes, ema_mode_set **out,
                                 ema_error *err)
{
    size_t nd = 2 * (size_t)N + (rim ? 1 : 0);
    ema_mode_set *ms;
    ema_status st = ema_mode_set_alloc(&ms, n_modes, nd, err);
    if (st)
        return st;
    ema_point *pts = ema_calloc(nd, sizeof *pts);
    if (!pts) {
        ema_mode_set_free(ms);
        return ema_fail(err, EMA_ENOMEM, "tire mode set: out of memory");
    }
    for (int i = 0; i < N; i++)
        for (int s = 0; s < 2; s++) {
            ema_point *q = &pts[i + s * N];
            q->node = (s ? ema_tire_sidewall_node0(N) : EMA_TIRE_TREAD_NODE0) + i;
            snprintf(q->label, sizeof q->label, "%c%d", s ? 'S' : 'T', i);
            ema_strlcpy(q->part, s ? "sidewall" : "tread", sizeof q->part);
            q->angle_deg = 360.0 * i / N;
            q->direction = EMA_DIR_RADIAL;
        }
    if (rim) {
        ema_point *q = &pts[2 * (size_t)N];
        q->node = ema_tire_rim_node(N);
        ema_strlcpy(q->label, "R", sizeof q->label);
        ema_strlcpy(q->part, "rim", sizeof q->part);
        q->angle_deg = 0.0;
        q->direction = EMA_DIR_RADIAL;
    }
    for (size_t j = 0; j < nd; j++) {
        ms->dof_node[j] = pts[j].node;
        ms->dof_dir[j] = EMA_DIR_RADIAL;
    }
    st = ema_mode_set_set_points(ms, pts, nd, err);
    free(pts);
    if (st) {
        ema_mode_set_free(ms);
        return st;
    }
    ema_strlcpy(ms->method, "tire-model", sizeof ms->method);
    ema_strlcpy(ms->scaling, "mass-normalised", sizeof ms->scaling);
    *out = ms;
    return EMA_OK;
}

/* One mode before it goes into the set: exported shape (n_exp entries). */
typedef struct {
    double f_hz;
    int family, n, member;
    double *shape;
} pmode;

static int cmp_pmode(const void *a, const void *b)
{
    const pmode *x = a, *y = b;
    if (x->f_hz != y->f_hz)
        return x->f_hz < y->f_hz ? -1 : 1;
    if (x->n != y->n)
        return x->n < y->n ? -1 : 1;
    if (x->family != y->family)
        return x->family - y->family;
    return x->member - y->member;
}

static ema_status fill_set(const ema_tire_params *p, int N, int rim, pmode *pm, size_t count,
                           ema_mode_set **out, ema_error *err)
{
    qsort(pm, count, sizeof *pm, cmp_pmode);
    ema_mode_set *ms = NULL;
    ema_status st = ema_tire_mode_set_new(N, rim, count, &ms, err);
    if (st)
        return st;
    for (size_t j = 0; j < count; j++) {
        ema_mode *m = &ms->modes[j];
        m->index = (int)j + 1;
        m->frequency_hz = pm[j].f_hz;
        m->n = pm[j].n;
        ema_strlcpy(m->family, family_names[pm[j].family], sizeof m->family);
        m->damping_ratio = ema_tire_damping_ratio(p, pm[j].family, pm[j].n, pm[j].f_hz);
        for (size_t i = 0; i < ms->n_dof; i++)
            m->shape[i] = pm[j].shape[i];
    }
    *out = ms;
    return EMA_OK;
}

static void free_pmodes(pmode *pm, size_t count)
{
    if (!pm)
        return;
    for (size_t j = 0; j < count; j++)
        free(pm[j].shape);
    free(pm);
}

/* per-harmonic (DFT / continuous) modes of a symmetric model */
static ema_status harmonic_modes(const ema_tire_params *p, int N, int continuous, int max_n,
                                 ema_mode_set **out, ema_error *err)
{
    layout L;
    get_layout(p, N, &L);
    size_t n_exp = 2 * (size_t)N + (L.rim ? 1 : 0);
    size_t cap = (size_t)(max_n + 1) * 2 * HMAX, count = 0;
    pmode *pm = ema_calloc(cap, sizeof *pm);
    if (!pm)
        return ema_fail(err, EMA_ENOMEM, "tire modes: out of memory");
    double ds = 2.0 * M_PI * p->belt_radius_m / N;
    ema_status st = EMA_OK;
    for (int n = 0; n <= max_n; n++) {
        int whole = n == 0 || 2 * n == N;
        int members = whole ? 1 : 2;
        harm h;
        harm_build(p, &L, sym_q(p, continuous ? 0 : N, n), n > 0, L.rim && n == 1, &h);
        double lam[HMAX], phi[HMAX * HMAX];
        harm_solve(&h, lam, phi);
        int d = h.d;
        double A = 1.0 / sqrt(ds * (whole ? N : 0.5 * N));
        for (int k = 0; k < d; k++) {
            double W = phi[h.iw + k * d], Vc = phi[h.ic + k * d];
            double Xr = h.ix >= 0 ? phi[h.ix + k * d] : 0.0, big = 0.0;
            for (int i = 0; i < d; i++)
                big = fmax(big, fabs(phi[i + k * d]) * sqrt(h.M[i]));
            if (fmax(fabs(W) * sqrt(h.M[h.iw]), fabs(Vc) * sqrt(h.M[h.ic])) < 1e-9 * big &&
                fabs(Xr) < 1e-9 * big)
                continue;
            double sign = (fabs(W) > 1e-12 * big ? W : Vc) < 0 ? -1.0 : 1.0;
            for (int mb = 0; mb < members; mb++) {
                pmode *q = &pm[count];
                q->shape = ema_calloc(n_exp, sizeof(double));
                if (!q->shape) {
                    st = ema_fail(err, EMA_ENOMEM, "tire modes: out of memory");
                    goto done;
                }
                count++;
                q->f_hz = l_hz(lam[k]);
                q->n = n;
                q->member = mb;
                q->family = W * Vc < 0 ? 1 : 0;
                for (int i = 0; i < N; i++) {
                    double th = 2.0 * M_PI * (double)n * i / N;
                    double c = mb ? sin(th) : cos(th);
                    q->shape[i] = sign * A * W * c;
                    q->shape[N + i] = sign * A * Vc * c;
                }
                if (L.rim)
                    q->shape[2 * N] = mb == 0 ? sign * A * Xr : 0.0;
            }
        }
    }
    st = fill_set(p, N, L.rim, pm, count, out, err);
done:
    free_pmodes(pm, count);
    return st;
}

/* dense modes of any model */
static ema_status dense_modes(const ema_tire_params *p, int N, int max_n, ema_mode_set **out,
                              ema_error *err)
{
    layout L;
    get_layout(p, N, &L);
    size_t nd = L.n_dof, NN = (size_t)N, n_exp = 2 * NN + (L.rim ? 1 : 0);
    size_t v_c = NN * (size_t)(1 + (L.extra ? 1 : 0)) + (size_t)L.c * NN;
    size_t X = NN * (size_t)(1 + (L.extra ? 1 : 0) + L.J);
    double *K = ema_calloc(nd * nd, sizeof *K), *Z = ema_calloc(nd * nd, sizeof *Z);
    double *m = ema_calloc(nd, sizeof *m), *w = ema_calloc(nd, sizeof *w);
    lapack_int *isuppz = ema_calloc(2 * nd, sizeof *isuppz);
    double *ct = ema_calloc(NN * (NN / 2 + 1), sizeof *ct);
    double *st_ = ema_calloc(NN * (NN / 2 + 1), sizeof *st_);
    pmode *pm = ema_calloc(nd, sizeof *pm);
    size_t count = 0;
    ema_status st = EMA_OK;
    if (!K || !Z || !m || !w || !isuppz || !ct || !st_ || !pm) {
        st = ema_fail(err, EMA_ENOMEM, "tire FD eigenproblem of %zu DOF: out of memory", nd);
        goto done;
    }
    if ((st = ema_tire_effect_assemble(p, N, K, nd, m, err)))
        goto done;
    for (size_t j = 0; j < nd; j++)
        for (size_t i = 0; i <= j; i++)
            K[i + j * nd] /= sqrt(m[i] * m[j]);
    lapack_int nfound = 0;
    lapack_int info = LAPACKE_dsyevr(LAPACK_COL_MAJOR, 'V', 'A', 'U', (lapack_int)nd, K,
                                     (lapack_int)nd, 0.0, 0.0, 0, 0, 0.0, &nfound, w, Z,
                                     (lapack_int)nd, isuppz);
    if (info < 0) {
        st = ema_fail(err, EMA_EINTERNAL, "dsyevr: argument %d is invalid", (int)-info);
        goto done;
    }
    if (info > 0 || nfound != (lapack_int)nd) {
        st = ema_fail(err, EMA_ENOCONV, "dsyevr: the eigensolver did not converge (info %d)",
                      (int)info);
        goto done;
    }
    for (size_t k = 0; k <= NN / 2; k++)
        for (size_t i = 0; i < NN; i++) {
            double th = 2.0 * M_PI * (double)k * (double)i / N;
            ct[i + k * NN] = cos(th);
            st_[i + k * NN] = sin(th);
        }
    for (size_t j = 0; j < nd; j++) {
        double *z = Z + j * nd, big = 0.0, ex = 0.0;
        for (size_t i = 0; i < nd; i++) {
            z[i] /= sqrt(m[i]);
            big = fmax(big, fabs(z[i]) * sqrt(m[i]));
        }
        for (size_t i = 0; i < NN; i++)
            ex = fmax(ex, fmax(fabs(z[i]) * sqrt(m[i]), fabs(z[v_c + i]) * sqrt(m[v_c + i])));
        if (L.rim)
            ex = fmax(ex, fabs(z[X]) * sqrt(m[X]));
        if (ex < 1e-7 * big)
            continue; /* no radial motion */
        /* dominant harmonic of tread and sidewall point */
        int best = 0;
        double bp = -1.0;
        for (size_t k = 0; k <= NN / 2; k++) {
            double pw = 0.0;
            for (int s = 0; s < 2; s++) {
                const double *x = s ? z + v_c : z;
                double a = 0.0, b = 0.0;
                for (size_t i = 0; i < NN; i++) {
                    a += x[i] * ct[i + k * NN];
                    b += x[i] * st_[i + k * NN];
                }
                pw += a * a + b * b;
            }
            if (pw > bp * (1.0 + 1e-9)) {
                bp = pw;
                best = (int)k;
            }
        }
        if (best > max_n)
            continue;
        pmode *q = &pm[count];
        q->shape = ema_calloc(n_exp, sizeof(double));
        if (!q->shape) {
            st = ema_fail(err, EMA_ENOMEM, "tire modes: out of memory");
            goto done;
        }
        count++;
        q->f_hz = l_hz(w[j]);
        q->n = best;
        double dot = 0.0;
        for (size_t i = 0; i < NN; i++) {
            q->shape[i] = z[i];
            q->shape[NN + i] = z[v_c + i];
            dot += z[i] * z[v_c + i];
        }
        if (L.rim)
            q->shape[2 * NN] = z[X];
        q->family = dot < 0 ? 1 : 0;
    }
    /* degenerate pairs onto cos / sin; orientation; member */
    for (size_t j = 0; j < count; j++) {
        pmode *a = &pm[j];
        int n = a->n;
        const double *c = ct + (size_t)n * NN, *s = st_ + (size_t)n * NN;
        double ca = 0, sa = 0;
        for (size_t i = 0; i < NN; i++) {
            ca += a->shape[i] * c[i];
            sa += a->shape[i] * s[i];
        }
        if (j + 1 < count && pm[j + 1].n == n && n != 0 && 2 * n != N &&
            fabs(pm[j + 1].f_hz - a->f_hz) <= 1e-8 * a->f_hz) {
            pmode *b = &pm[j + 1];
            double cb = 0, sb = 0;
            for (size_t i = 0; i < NN; i++) {
                cb += b->shape[i] * c[i];
                sb += b->shape[i] * s[i];
            }
            double r = hypot(sa, sb);
            double al = r > 0 ? sb / r : 1.0, be = r > 0 ? -sa / r : 0.0;
            double ca2 = al * ca + be * cb, sb2 = -be * sa + al * sb;
            double sga = ca2 < 0 ? -1.0 : 1.0, sgb = sb2 < 0 ? -1.0 : 1.0;
            for (size_t i = 0; i < n_exp; i++) {
                double x = a->shape[i], y = b->shape[i];
                a->shape[i] = sga * (al * x + be * y);
                b->shape[i] = sgb * (-be * x + al * y);
            }
            a->member = 0;
            b->member = 1;
            b->family = a->family;
            j++;
            continue;
        }
        double sg = fabs(ca) >= fabs(sa) ? (ca < 0 ? -1.0 : 1.0) : (sa < 0 ? -1.0 : 1.0);
        a->member = fabs(ca) >= fabs(sa) ? 0 : 1;
        for (size_t i = 0; i < n_exp; i++)
            a->shape[i] *= sg;
    }
    st = fill_set(p, N, L.rim, pm, count, out, err);
done:
    free(K), free(Z), free(m), free(w), free(isuppz), free(ct), free(st_);
    free_pmodes(pm, count);
    return st;
}

ema_status ema_tire_effect_modes(const ema_tire_params *p, int n_segments, ema_tire_solver solver,
                                 int max_wavenumber, ema_mode_set **out, ema_error *err)
{
    *out = NULL;
    ema_status st = ema_tire_params_check(p, err);
    if (st)
        return st;
    int N = n_segments;
    if ((int)solver < EMA_TIRE_SOLVER_DFT || (int)solver > EMA_TIRE_SOLVER_CONTINUOUS)
        return ema_fail(err, EMA_EINVAL, "solver = %d: expected dft, dense or continuous",
                        (int)solver);
    int dense = !ema_tire_effect_symmetric(p->effect) || solver == EMA_TIRE_SOLVER_DENSE;
    int n_max_seg = ema_tire_max_segments(dense ? EMA_TIRE_SOLVER_DENSE : solver);
    if (N < 3 || N > n_max_seg)
        return ema_fail(err, EMA_EINVAL, "n_segments = %d: expected 3..%d (%s path%s)", N,
                        n_max_seg, dense ? "dense" : ema_tire_solver_name(solver),
                        dense && solver != EMA_TIRE_SOLVER_DENSE ? ": effect "
                        "without rotational symmetry" : "");
    if (max_wavenumber < 0)
        max_wavenumber = N / 2;
    if (max_wavenumber > N / 2)
        return ema_fail(err, EMA_EINVAL,
                        "max_wavenumber = %d: expected <= n_segments / 2 = %d (n_segments = %d "
                        "is too small for the wavenumbers asked)", max_wavenumber, N / 2, N);
    layout Ls;
    get_layout(p, N, &Ls);
    double per_n = 1.0 + (Ls.extra ? 1.0 : 0.0) + Ls.J + (Ls.rim ? 1.0 : 0.0);
    double n_modes_max = dense ? (double)Ls.n_dof : (double)(max_wavenumber + 1) * 2.0 * per_n;
    if (n_modes_max * (2.0 * N + 1.0) * 16.0 > EMA_TIRE_MAX_SHAPE_BYTES)
        return ema_fail(err, EMA_EINVAL, "n_segments = %d with wavenumbers up to %d: the shapes "
                        "would take %.3g GB (limit %.3g GB): ask for fewer wavenumbers", N,
                        max_wavenumber, n_modes_max * (2.0 * N + 1.0) * 16.0 / 1e9,
                        EMA_TIRE_MAX_SHAPE_BYTES / 1e9);
    if (dense)
        return dense_modes(p, N, max_wavenumber, out, err);
    return harmonic_modes(p, N, solver == EMA_TIRE_SOLVER_CONTINUOUS, max_wavenumber, out, err);
}
