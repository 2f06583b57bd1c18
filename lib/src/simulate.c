/* Virtual hammer tests: exact modal time responses to hammer pulses, an anti-aliased acquisition
 * at an oversampled rate, sensor noise, 24-bit quantisation and the campaign files. */
#include <complex.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <jansson.h>
#include <sndfile.h>

#include "ema/io.h"
#include "ema/simulate.h"
#include "internal.h"
#include "json_util.h"

#define TWO_PI 6.283185307179586476925

/* ---- model ---- */

ema_status ema_simulate_model_alloc(ema_simulate_model **out, size_t n_modes, size_t n_dof,
                                    ema_error *err)
{
    *out = NULL;
    if (n_modes == 0 || n_dof == 0)
        return ema_fail(err, EMA_EINVAL, "model of %zu modes over %zu DOFs: expected both >= 1",
                        n_modes, n_dof);
    if (n_dof > ((size_t)-1) / sizeof(double) / n_modes)
        return ema_fail(err, EMA_ENOMEM, "model of %zu x %zu: too large", n_dof, n_modes);
    ema_simulate_model *m = ema_calloc(1, sizeof *m);
    if (!m)
        return ema_fail(err, EMA_ENOMEM, "model: out of memory");
    m->n_modes = n_modes;
    m->n_dof = n_dof;
    m->frequency_hz = ema_calloc(n_modes, sizeof(double));
    m->damping_ratio = ema_calloc(n_modes, sizeof(double));
    m->shape = ema_calloc(n_modes * n_dof, sizeof(double));
    m->dof_node = ema_calloc(n_dof, sizeof(int));
    if (!m->frequency_hz || !m->damping_ratio || !m->shape || !m->dof_node) {
        ema_simulate_model_free(m);
        return ema_fail(err, EMA_ENOMEM, "model of %zu x %zu: out of memory", n_dof, n_modes);
    }
    *out = m;
    return EMA_OK;
}

void ema_simulate_model_free(ema_simulate_model *m)
{
    if (!m)
        return;
    free(m->frequency_hz);
    free(m->damping_ratio);
    free(m->shape);
    free(m->dof_node);
    free(m);
}

ema_status ema_simulate_model_from_modes(const ema_mode_set *set, size_t n, const int *node,
                                         const int *set_node, ema_simulate_model **out,
                                         ema_error *err)
{
    *out = NULL;
    if (!set || set->n_modes == 0)
        return ema_fail(err, EMA_EINVAL, "mode set: expected at least one mode");
    if (strcmp(set->scaling, "mass-normalised") != 0)
        return ema_fail(err, EMA_EINVAL, "mode set scaling \"%s\": expected \"mass-normalised\"",
                        set->scaling);
    ema_simulate_model *m;
    ema_status st = ema_simulate_model_alloc(&m, set->n_modes, n, err);
    if (st)
        return st;
    for (size_t j = 0; j < n; j++) {
        if (node[j] < 1) {
            ema_simulate_model_free(m);
            return ema_fail(err, EMA_EINVAL, "node[%zu] = %d: expected >= 1", j, node[j]);
        }
        for (size_t i = 0; i < j; i++)
            if (node[i] == node[j]) {
                ema_simulate_model_free(m);
                return ema_fail(err, EMA_EINVAL, "node %d given twice", node[j]);
            }
        m->dof_node[j] = node[j];
    }
    for (size_t r = 0; r < set->n_modes; r++) {
        const ema_mode *md = &set->modes[r];
        if (!(md->frequency_hz > 0) || !isfinite(md->frequency_hz) ||
            !(md->damping_ratio >= 0 && md->damping_ratio < 1)) {
            ema_simulate_model_free(m);
            return ema_fail(err, EMA_EINVAL,
                            "mode %zu: frequency %g Hz, damping ratio %g: expected > 0 and in "
                            "[0, 1)", r + 1, md->frequency_hz, md->damping_ratio);
        }
        m->frequency_hz[r] = md->frequency_hz;
        m->damping_ratio[r] = md->damping_ratio;
        double amax = 0, imax = 0;
        for (size_t k = 0; k < set->n_dof; k++) {
            amax = fmax(amax, cabs(md->shape[k]));
            imax = fmax(imax, fabs(cimag(md->shape[k])));
        }
        if (imax > 1e-9 * amax) {
            ema_simulate_model_free(m);
            return ema_fail(err, EMA_EINVAL, "mode %zu: complex shape: expected real coefficients",
                            r + 1);
        }
        for (size_t j = 0; j < n; j++) {
            if (set_node[j] == 0)
                continue;
            size_t k = 0;
            while (k < set->n_dof && set->dof_node[k] != set_node[j])
                k++;
            if (k == set->n_dof) {
                ema_simulate_model_free(m);
                return ema_fail(err, EMA_EINVAL, "node %d is not a DOF of the mode set",
                                set_node[j]);
            }
            m->shape[j + r * n] = creal(md->shape[k]);
        }
    }
    *out = m;
    return EMA_OK;
}

/* ---- pulses ---- */

/* A pulse is a sum of complex exponentials a e^{s tau}, tau = t - t0, on [0, T]. */
typedef struct {
    int n;
    double complex a[3];
    double complex s[3];
} pulse_terms;

static void pulse_expand(const ema_simulate_pulse *p, pulse_terms *pt)
{
    double w = M_PI / p->duration_s;
    double f = p->peak_n;
    if (p->shape == EMA_SIMULATE_HANN) {
        /* F sin^2(w tau) = F/2 - F/4 e^{2 i w tau} - F/4 e^{-2 i w tau} */
        pt->n = 3;
        pt->a[0] = f / 2, pt->s[0] = 0;
        pt->a[1] = -f / 4, pt->s[1] = 2 * I * w;
        pt->a[2] = -f / 4, pt->s[2] = -2 * I * w;
    } else {
        /* F sin(w tau) = F/(2i) e^{i w tau} - F/(2i) e^{-i w tau} */
        pt->n = 2;
        pt->a[0] = f / (2 * I), pt->s[0] = I * w;
        pt->a[1] = -f / (2 * I), pt->s[1] = -I * w;
    }
}

static double pulse_value(const ema_simulate_pulse *p, double t)
{
    double tau = t - p->start_s;
    if (tau < 0 || tau > p->duration_s)
        return 0;
    double s = sin(M_PI * tau / p->duration_s);
    return p->peak_n * (p->shape == EMA_SIMULATE_HANN ? s * s : s);
}

void ema_simulate_force(const ema_simulate_pulse *pulses, size_t n_pulses, double t0_s,
                        double fs_hz, size_t n, double *out)
{
    for (size_t k = 0; k < n; k++) {
        double t = t0_s + (double)k / fs_hz, f = 0;
        for (size_t p = 0; p < n_pulses; p++)
            f += pulse_value(&pulses[p], t);
        out[k] = f;
    }
}

/* (e^x - 1) / x, accurate for small |x|. */
static double complex exprel(double complex x)
{
    if (cabs(x) < 1e-3)
        return 1 + x / 2 * (1 + x / 3 * (1 + x / 4 * (1 + x / 5)));
    return (cexp(x) - 1) / x;
}

/* One contribution: the pulse's part inside the step (t_prev, t_n], for the mode with pole lam:
 * the integral of e^{lam (t_n - tau)} g(tau) over the overlap [a, b]. */
typedef struct {
    size_t sample;  /* n */
    size_t pulse;
    double a, b;    /* overlap of (t_{n-1}, t_n] with the contact, s */
} contribution;

static int contribution_cmp(const void *x, const void *y)
{
    const contribution *p = x, *q = y;
    return (p->sample > q->sample) - (p->sample < q->sample);
}

/* List the (sample, pulse) steps with contact, sorted by sample. */
static ema_status list_contributions(const ema_simulate_pulse *pulses, size_t n_pulses,
                                     double fs_hz, size_t n, contribution **out, size_t *n_out,
                                     ema_error *err)
{
    size_t cap = 0;
    for (size_t p = 0; p < n_pulses; p++)
        cap += (size_t)(pulses[p].duration_s * fs_hz) + 3;
    contribution *c = ema_calloc(cap ? cap : 1, sizeof *c);
    if (!c)
        return ema_fail(err, EMA_ENOMEM, "pulse table: out of memory");
    size_t m = 0;
    for (size_t p = 0; p < n_pulses; p++) {
        double t0 = pulses[p].start_s, t1 = t0 + pulses[p].duration_s;
        /* first sample whose step (t_{n-1}, t_n] reaches past t0 */
        double nf = floor(t0 * fs_hz);
        size_t k = nf < 0 ? 0 : (size_t)nf;
        for (; k < n && m < cap; k++) {
            double tn = (double)k / fs_hz, tp = k > 0 ? (double)(k - 1) / fs_hz : 0;
            double a = fmax(tp, t0), b = fmin(tn, t1);
            if (tp >= t1)
                break;
            if (b > a)
                c[m++] = (contribution){k, p, a, b};
        }
    }
    qsort(c, m, sizeof *c, contribution_cmp);
    *out = c;
    *n_out = m;
    return EMA_OK;
}

/* The accelerations; force (n samples, or NULL: the pulse train's samples) is what the direct
 * term phi_j phi_i f(t) uses, so that an anti-aliased force can stand in for it. */
static ema_status accel_core(const ema_simulate_model *m, size_t exc_dof, const size_t *resp_dof,
                             size_t n_resp, const ema_simulate_pulse *pulses, size_t n_pulses,
                             double fs_hz, size_t n, const double *force, double *out,
                             ema_error *err)
{
    if (exc_dof >= m->n_dof)
        return ema_fail(err, EMA_EINVAL, "excitation DOF %zu: expected < %zu", exc_dof, m->n_dof);
    for (size_t c = 0; c < n_resp; c++)
        if (resp_dof[c] >= m->n_dof)
            return ema_fail(err, EMA_EINVAL, "response DOF %zu: expected < %zu", resp_dof[c],
                            m->n_dof);
    if (!(fs_hz > 0) || !isfinite(fs_hz))
        return ema_fail(err, EMA_EINVAL, "fs_hz = %g: expected > 0", fs_hz);
    for (size_t p = 0; p < n_pulses; p++)
        if (!(pulses[p].start_s >= 0) || !(pulses[p].duration_s > 0) ||
            !isfinite(pulses[p].start_s + pulses[p].duration_s + pulses[p].peak_n))
            return ema_fail(err, EMA_EINVAL,
                            "pulse %zu: start %g s, duration %g s: expected start >= 0 and "
                            "duration > 0", p, pulses[p].start_s, pulses[p].duration_s);
    memset(out, 0, n * n_resp * sizeof *out);
    if (n == 0)
        return EMA_OK;
    contribution *con = NULL;
    size_t n_con = 0;
    ema_status st = list_contributions(pulses, n_pulses, fs_hz, n, &con, &n_con, err);
    if (st)
        return st;
    pulse_terms *pt = ema_calloc(n_pulses ? n_pulses : 1, sizeof *pt);
    double *f = ema_calloc(n, sizeof *f);
    double *y = ema_calloc(n, sizeof *y);
    double *w = ema_calloc(n_resp, sizeof *w);
    if (!pt || !f || !y || !w) {
        free(con), free(pt), free(f), free(y), free(w);
        return ema_fail(err, EMA_ENOMEM, "simulation of %zu samples: out of memory", n);
    }
    for (size_t p = 0; p < n_pulses; p++)
        pulse_expand(&pulses[p], &pt[p]);
    if (force)
        memcpy(f, force, n * sizeof *f);
    else
        ema_simulate_force(pulses, n_pulses, 0, fs_hz, n, f);
    double dt = 1 / fs_hz;
    double *feed = w; /* reuse as the direct (feedthrough) coefficient accumulator first */
    for (size_t c = 0; c < n_resp; c++) {
        feed[c] = 0;
        for (size_t r = 0; r < m->n_modes; r++)
            feed[c] += m->shape[resp_dof[c] + r * m->n_dof] * m->shape[exc_dof + r * m->n_dof];
    }
    /* direct term: every mode's acceleration contains phi_i f(t) */
    for (size_t c = 0; c < n_resp; c++)
        for (size_t k = 0; k < n; k++)
            out[k + c * n] = feed[c] * f[k];
    for (size_t r = 0; r < m->n_modes; r++) {
        double phi_i = m->shape[exc_dof + r * m->n_dof];
        int any = 0;
        for (size_t c = 0; c < n_resp; c++) {
            w[c] = m->shape[resp_dof[c] + r * m->n_dof] * phi_i;
            any |= w[c] != 0;
        }
        if (!any)
            continue;
        double om = TWO_PI * m->frequency_hz[r], zeta = m->damping_ratio[r];
        double wd = om * sqrt(1 - zeta * zeta);
        double complex lam = -zeta * om + I * wd;
        double complex step = cexp(lam * dt), cq = lam * lam / wd;
        /* z(t) = int_0^t e^{lam (t - tau)} f(tau) dtau; q = Im z / wd, q'' = f + Im(lam^2 z) / wd */
        double complex z = 0;
        size_t ic = 0;
        for (size_t k = 0; k < n; k++) {
            z *= step;
            while (ic < n_con && con[ic].sample == k) {
                const contribution *cc = &con[ic++];
                const pulse_terms *q = &pt[cc->pulse];
                double tn = (double)k * dt, t0 = pulses[cc->pulse].start_s;
                double h = cc->b - cc->a;
                for (int e = 0; e < q->n; e++)
                    z += q->a[e] * cexp(lam * (tn - cc->a) + q->s[e] * (cc->a - t0)) * h *
                         exprel((q->s[e] - lam) * h);
            }
            y[k] = cimag(cq * z);
        }
        for (size_t c = 0; c < n_resp; c++)
            if (w[c] != 0)
                for (size_t k = 0; k < n; k++)
                    out[k + c * n] += w[c] * y[k];
    }
    free(con), free(pt), free(f), free(y), free(w);
    return EMA_OK;
}

ema_status ema_simulate_accel(const ema_simulate_model *m, size_t exc_dof, const size_t *resp_dof,
                              size_t n_resp, const ema_simulate_pulse *pulses, size_t n_pulses,
                              double fs_hz, size_t n, double *out, ema_error *err)
{
    return accel_core(m, exc_dof, resp_dof, n_resp, pulses, n_pulses, fs_hz, n, NULL, out, err);
}

/* ---- virtual hammer test ---- */

void ema_simulate_config_default(ema_simulate_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->fs_hz = 2560;
    cfg->oversample = 0;
    cfg->hits = 3;
    cfg->hit_period_s = 1.25;
    cfg->first_hit_s = 0.1;
    cfg->delay_jitter_s = 0.02;
    cfg->shape = EMA_SIMULATE_HALF_SINE;
    cfg->pulse_duration_s = 2e-3;
    cfg->duration_jitter = 0.1;
    cfg->peak_force_n = 800;
    cfg->amplitude_jitter = 0.2;
    cfg->snr_db = 50;
    cfg->noise_window_s = 1.0;
    cfg->headroom = 2;
    cfg->double_hit_in = 0;
    cfg->overload_in = 0;
    cfg->overload_factor = 1.5;
    cfg->seed = 1;
    cfg->band_hz[0] = 20;
    cfg->band_hz[1] = 320;
    cfg->trigger_level = 0.1;
    cfg->pretrigger_s = 0.01;
    cfg->block_s = 1.0;
    cfg->force_window_s = 0.01;
    cfg->exp_window_end = 0.2;
}

/* splitmix64: a small deterministic generator; one stream per recording. */
typedef struct {
    uint64_t s;
} rng_t;

static uint64_t rng_next(rng_t *g)
{
    uint64_t z = (g->s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static double rng_uniform(rng_t *g)
{
    return (double)(rng_next(g) >> 11) * (1.0 / 9007199254740992.0);
}

static double rng_normal(rng_t *g)
{
    double u1 = 1 - rng_uniform(g), u2 = rng_uniform(g); /* u1 in (0, 1] */
    return sqrt(-2 * log(u1)) * cos(TWO_PI * u2);
}

static rng_t rng_stream(uint64_t seed, uint64_t stream)
{
    rng_t g = {seed};
    g.s = rng_next(&g) ^ ((stream + 1) * 0xD1B54A32D192ED03ULL);
    rng_next(&g);
    return g;
}

/* Modified Bessel function I0 by its power series (fine for the Kaiser window's x <= 20). */
static double bessel_i0(double x)
{
    double sum = 1, term = 1, q = x * x / 4;
    for (int k = 1; k < 200 && term > 1e-17 * sum; k++) {
        term *= q / ((double)k * k);
        sum += term;
    }
    return sum;
}

/* Linear-phase anti-aliasing low-pass for decimation by M: Kaiser-windowed sinc, cut-off
 * 0.45 fs_out, transition 0.4..0.5 fs_out, about 90 dB stop-band attenuation, DC gain 1.
 * Length 2 D + 1; its delay D (simulation-rate samples) is compensated when decimating. */
static double *fir_design(int M, size_t *half)
{
    size_t D = (size_t)ceil(28.6 * M);
    size_t L = 2 * D + 1;
    double *h = ema_calloc(L, sizeof *h);
    if (!h)
        return NULL;
    double fc = 0.45 / M, beta = 0.1102 * (90 - 8.7), i0b = bessel_i0(beta), sum = 0;
    for (size_t i = 0; i < L; i++) {
        double x = (double)i - (double)D, r = x / (double)D;
        double sinc = x == 0 ? 1 : sin(TWO_PI * fc * x) / (TWO_PI * fc * x);
        h[i] = 2 * fc * sinc * bessel_i0(beta * sqrt(fmax(0, 1 - r * r))) / i0b;
        sum += h[i];
    }
    for (size_t i = 0; i < L; i++)
        h[i] /= sum;
    *half = D;
    return h;
}

/* out[k] = sum_i h[i] x[k M + D - i], k = 0..n_out-1 (x is zero outside 0..n_x-1). */
static void decimate(const double *x, size_t n_x, const double *h, size_t D, int M, double *out,
                     size_t n_out)
{
    for (size_t k = 0; k < n_out; k++) {
        size_t c = k * (size_t)M + D; /* index aligned with h[0] */
        double acc = 0;
        size_t i0 = c >= n_x ? c - n_x + 1 : 0;
        for (size_t i = i0; i <= 2 * D && i <= c; i++)
            acc += h[i] * x[c - i];
        out[k] = acc;
    }
}

/* Round a positive value up to 1, 2, 2.5 or 5 x 10^k. */
static double nice_up(double x)
{
    double e = pow(10, floor(log10(x)));
    static const double steps[] = {1, 2, 2.5, 5, 10};
    for (int i = 0; i < 5; i++)
        if (steps[i] * e >= x * (1 - 1e-12))
            return steps[i] * e;
    return 10 * e;
}

int32_t ema_simulate_quantise(double x, double scale)
{
    double v = nearbyint(x / scale * 8388608.0);
    if (!(v >= -8388608.0))
        return -8388608;
    if (v > 8388607.0)
        return 8388607;
    return (int32_t)v;
}

void ema_simulate_campaign_free(ema_simulate_campaign *c)
{
    if (!c)
        return;
    free(c->data);
    free(c->scale);
    free(c->noise_rms);
    free(c->resp_node);
    free(c->exc_node);
    free(c->points);
    free(c->pulse_first);
    free(c->pulses);
    free(c);
}

static int label_ok(const char *s)
{
    if (!s[0])
        return 0;
    for (; *s; s++)
        if (!((*s >= 'a' && *s <= 'z') || (*s >= 'A' && *s <= 'Z') || (*s >= '0' && *s <= '9') ||
              *s == '-' || *s == '_'))
            return 0;
    return 1;
}

static ema_status check_config(const ema_simulate_config *c, size_t n_rec, ema_error *err)
{
#define BAD(cond, ...)                                                                             \
    do {                                                                                           \
        if (cond)                                                                                  \
            return ema_fail(err, EMA_EINVAL, __VA_ARGS__);                                         \
    } while (0)
    BAD(!(c->fs_hz >= 64 && c->fs_hz <= 1e6) || c->fs_hz != floor(c->fs_hz),
        "fs_hz = %g: expected an integer in [64, 1e6]", c->fs_hz);
    BAD(c->oversample != 0 && (c->oversample < 2 || c->oversample > 64),
        "oversample = %d: expected 0 (automatic) or 2..64", c->oversample);
    BAD(c->hits < 1 || c->hits > 64, "hits = %zu: expected 1..64", c->hits);
    BAD(!(c->pulse_duration_s > 0 && c->pulse_duration_s < 0.1),
        "pulse_duration_s = %g: expected in (0, 0.1)", c->pulse_duration_s);
    BAD(!(c->duration_jitter >= 0 && c->duration_jitter < 0.5),
        "duration_jitter = %g: expected in [0, 0.5)", c->duration_jitter);
    BAD(!(c->peak_force_n > 0 && isfinite(c->peak_force_n)), "peak_force_n = %g: expected > 0",
        c->peak_force_n);
    BAD(!(c->amplitude_jitter >= 0 && c->amplitude_jitter < 1),
        "amplitude_jitter = %g: expected in [0, 1)", c->amplitude_jitter);
    BAD(!(c->first_hit_s >= 0) || !(c->delay_jitter_s >= 0), "first_hit_s = %g, delay_jitter_s = %g: expected >= 0",
        c->first_hit_s, c->delay_jitter_s);
    double longest = c->first_hit_s + c->delay_jitter_s + 0.02 +
                     c->pulse_duration_s * (1 + c->duration_jitter);
    BAD(!(c->hit_period_s > longest && c->hit_period_s <= 600),
        "hit_period_s = %g: expected in (%g, 600] (first hit, delay and rebound must fit)",
        c->hit_period_s, longest);
    BAD(!(c->snr_db > 0), "snr_db = %g: expected > 0 (INFINITY for no noise)", c->snr_db);
    BAD(!(c->noise_window_s > 0), "noise_window_s = %g: expected > 0", c->noise_window_s);
    BAD(!(c->headroom >= 1 && isfinite(c->headroom)), "headroom = %g: expected >= 1", c->headroom);
    BAD(c->double_hit_in > n_rec, "double_hit_in = %zu: expected 0..%zu", c->double_hit_in, n_rec);
    BAD(c->overload_in > n_rec, "overload_in = %zu: expected 0..%zu", c->overload_in, n_rec);
    BAD(!(c->overload_factor > 1 && c->overload_factor < 1000),
        "overload_factor = %g: expected in (1, 1000)", c->overload_factor);
    BAD(!(c->band_hz[0] >= 0 && c->band_hz[1] > c->band_hz[0] && c->band_hz[1] <= c->fs_hz / 2),
        "band_hz = [%g, %g]: expected 0 <= lo < hi <= fs_hz / 2", c->band_hz[0], c->band_hz[1]);
    BAD(!(c->trigger_level > 0 && c->trigger_level < 1), "trigger_level = %g: expected in (0, 1)",
        c->trigger_level);
    BAD(!(c->pretrigger_s >= 0 && c->pretrigger_s < c->first_hit_s + 1e-12),
        "pretrigger_s = %g: expected in [0, first_hit_s]", c->pretrigger_s);
    /* the last hit's block, from its contact start minus the pretrigger, ends in the recording */
    BAD(!(c->block_s > 0 && c->block_s <= c->hit_period_s - c->first_hit_s - c->delay_jitter_s +
                                              c->pretrigger_s + 1e-9),
        "block_s = %g: expected > 0 and <= hit_period_s - first_hit_s - delay_jitter_s + "
        "pretrigger_s", c->block_s);
    BAD(!(c->force_window_s > 0 && c->force_window_s <= c->block_s),
        "force_window_s = %g: expected in (0, block_s]", c->force_window_s);
    BAD(!(c->exp_window_end > 0 && c->exp_window_end <= 1), "exp_window_end = %g: expected in (0, 1]",
        c->exp_window_end);
#undef BAD
    return EMA_OK;
}

static long model_dof(const ema_simulate_model *m, int node)
{
    for (size_t j = 0; j < m->n_dof; j++)
        if (m->dof_node[j] == node)
            return (long)j;
    return -1;
}

static const ema_point *layout_point(const ema_simulate_layout *l, int node)
{
    for (size_t i = 0; i < l->n_points; i++)
        if (l->points[i].node == node)
            return &l->points[i];
    return NULL;
}

/* Pulses of one recording: hit h starts at h period + first + U jitter; the double hit adds a
 * rebound. Hit `fault` (or SIZE_MAX) is the one the faults apply to. */
static size_t make_pulses(const ema_simulate_config *c, rng_t *g, int double_hit, size_t fault,
                          ema_simulate_pulse *p)
{
    size_t n = 0;
    for (size_t h = 0; h < c->hits; h++) {
        ema_simulate_pulse q;
        q.shape = c->shape;
        q.start_s = (double)h * c->hit_period_s + c->first_hit_s + rng_uniform(g) * c->delay_jitter_s;
        q.duration_s = c->pulse_duration_s * (1 + c->duration_jitter * (2 * rng_uniform(g) - 1));
        q.peak_n = c->peak_force_n * (1 + c->amplitude_jitter * (2 * rng_uniform(g) - 1));
        p[n++] = q;
        if (double_hit && h == fault) {
            ema_simulate_pulse b = q;
            b.start_s = q.start_s + 5e-3 + 15e-3 * rng_uniform(g);
            b.duration_s = q.duration_s * (0.8 + 0.2 * rng_uniform(g));
            b.peak_n = q.peak_n * (0.3 + 0.3 * rng_uniform(g));
            p[n++] = b;
        }
    }
    return n;
}

/* Simulate the decimated channels (force, responses) of a pulse train into out (n_chan x n_out). */
/* The force at the simulation rate fs_os, itself anti-aliased: the pulses are evaluated Q = 16
 * times finer around their contact and low-passed with the Q-fold decimation filter h2 (half
 * length D2), so that the pulse's slowly decaying spectrum does not fold back at fs_os. */
static void force_bandlimited(const ema_simulate_pulse *p, size_t n_p, double fs_os,
                              const double *h2, size_t D2, int Q, double *x, size_t n_os)
{
    memset(x, 0, n_os * sizeof *x);
    double fine = fs_os * Q;
    for (size_t q = 0; q < n_p; q++) {
        double lo = (p[q].start_s - (double)D2 / fine) * fs_os;
        double hi = (p[q].start_s + p[q].duration_s + (double)D2 / fine) * fs_os;
        size_t k0 = lo > 0 ? (size_t)floor(lo) : 0;
        for (size_t k = k0; k < n_os && (double)k <= hi + 1; k++) {
            double acc = 0;
            for (size_t i = 0; i <= 2 * D2; i++)
                acc += h2[i] * pulse_value(&p[q], ((double)k * Q + (double)D2 - (double)i) / fine);
            x[k] += acc;
        }
    }
}

static ema_status acquire(const ema_simulate_model *m, size_t exc, const size_t *resp,
                          size_t n_resp, const ema_simulate_pulse *p, size_t n_p, double fs_os,
                          int M, const double *h, size_t D, const double *h2, size_t D2,
                          double *x, size_t n_os, double *out, size_t n_out, ema_error *err)
{
    force_bandlimited(p, n_p, fs_os, h2, D2, 16, x, n_os);
    ema_status st = accel_core(m, exc, resp, n_resp, p, n_p, fs_os, n_os, x, x + n_os, err);
    if (st)
        return st;
    for (size_t c = 0; c <= n_resp; c++)
        decimate(x + c * n_os, n_os, h, D, M, out + c * n_out, n_out);
    return EMA_OK;
}

ema_status ema_simulate_run(const ema_simulate_model *m, const ema_simulate_layout *layout,
                            const ema_simulate_config *cfg, ema_simulate_campaign **out,
                            ema_error *err)
{
    *out = NULL;
    const ema_simulate_layout *L = layout;
    if (L->n_rec == 0 || L->n_resp == 0)
        return ema_fail(err, EMA_EINVAL, "layout: expected at least one recording and one response");
    ema_status st = check_config(cfg, L->n_rec, err);
    if (st)
        return st;
    size_t n_resp = L->n_resp, n_chan = n_resp + 1, n_rec = L->n_rec;
    size_t *resp = ema_calloc(n_resp, sizeof *resp);
    if (!resp)
        return ema_fail(err, EMA_ENOMEM, "out of memory");
    for (size_t c = 0; c < n_resp; c++) {
        long j = model_dof(m, L->resp_node[c]);
        if (j < 0 || !layout_point(L, L->resp_node[c])) {
            free(resp);
            return ema_fail(err, EMA_EINVAL, "response node %d: not a DOF of the model and a point",
                            L->resp_node[c]);
        }
        resp[c] = (size_t)j;
    }
    for (size_t r = 0; r < n_rec; r++) {
        const ema_point *pt = layout_point(L, L->exc_node[r]);
        if (model_dof(m, L->exc_node[r]) < 0 || !pt) {
            free(resp);
            return ema_fail(err, EMA_EINVAL, "excitation node %d: not a DOF of the model and a point",
                            L->exc_node[r]);
        }
        if (!label_ok(pt->label)) {
            free(resp);
            return ema_fail(err, EMA_EINVAL,
                            "point %d label \"%s\": expected letters, digits, '-' or '_' (it names "
                            "the recording file)", pt->node, pt->label);
        }
        for (size_t q = 0; q < r; q++)
            if (strcmp(layout_point(L, L->exc_node[q])->label, pt->label) == 0) {
                free(resp);
                return ema_fail(err, EMA_EINVAL, "recordings %zu and %zu: same label \"%s\"",
                                q + 1, r + 1, pt->label);
            }
    }
    int M = cfg->oversample;
    if (M == 0) {
        double f_top = 0;
        for (size_t r = 0; r < m->n_modes; r++)
            f_top = fmax(f_top, m->frequency_hz[r]);
        double need = ceil((f_top + cfg->fs_hz) / cfg->fs_hz);
        if (need > 64) {
            free(resp);
            return ema_fail(err, EMA_EINVAL,
                            "highest modal frequency %g Hz: expected below 63 fs_hz for the "
                            "anti-aliased simulation", f_top);
        }
        M = need < 4 ? 4 : (int)need;
    }
    ema_simulate_campaign *c = ema_calloc(1, sizeof *c);
    size_t n_out = (size_t)llround((double)cfg->hits * cfg->hit_period_s * cfg->fs_hz);
    size_t D = 0;
    double *h = fir_design(M, &D);
    size_t D2 = 0;
    double *h2 = fir_design(16, &D2);
    size_t n_os = (n_out - 1) * (size_t)M + D + 1;
    double *x = ema_calloc(n_os, n_chan * sizeof(double));
    double *extra = ema_calloc(n_out, n_chan * sizeof(double));
    size_t max_p = cfg->hits + 1;
    if (c) {
        c->data = ema_calloc(n_out * n_chan, n_rec * sizeof(double));
        c->scale = ema_calloc(n_chan, sizeof(double));
        c->noise_rms = ema_calloc(n_chan, n_rec * sizeof(double));
        c->resp_node = ema_calloc(n_resp, sizeof(int));
        c->exc_node = ema_calloc(n_rec, sizeof(int));
        c->points = ema_calloc(L->n_points ? L->n_points : 1, sizeof(ema_point));
        c->pulse_first = ema_calloc(n_rec + 1, sizeof(size_t));
        c->pulses = ema_calloc(n_rec * max_p, sizeof(ema_simulate_pulse));
    }
    if (!c || !h || !h2 || !x || !extra || !c->data || !c->scale || !c->noise_rms || !c->resp_node ||
        !c->exc_node || !c->points || !c->pulse_first || !c->pulses) {
        free(resp), free(h), free(h2), free(x), free(extra);
        ema_simulate_campaign_free(c);
        return ema_fail(err, EMA_ENOMEM, "simulation of %zu recordings x %zu channels x %zu "
                        "samples: out of memory", n_rec, n_chan, n_out);
    }
    c->cfg = *cfg;
    c->fs_hz = cfg->fs_hz;
    c->oversample = M;
    c->n_samples = n_out;
    c->n_chan = n_chan;
    c->n_rec = n_rec;
    c->n_points = L->n_points;
    memcpy(c->points, L->points, L->n_points * sizeof(ema_point));
    memcpy(c->resp_node, L->resp_node, n_resp * sizeof(int));
    memcpy(c->exc_node, L->exc_node, n_rec * sizeof(int));
    double fs_os = cfg->fs_hz * M;
    size_t fault = cfg->hits >= 2 ? 1 : 0;
    size_t n_p_total = 0;
    size_t ov_first = 0, ov_count = 0;
    for (size_t r = 0; r < n_rec && !st; r++) {
        rng_t g = rng_stream(cfg->seed, r);
        ema_simulate_pulse *p = c->pulses + n_p_total;
        size_t n_p = make_pulses(cfg, &g, cfg->double_hit_in == r + 1, fault, p);
        c->pulse_first[r] = n_p_total;
        n_p_total += n_p;
        c->pulse_first[r + 1] = n_p_total;
        size_t exc = (size_t)model_dof(m, L->exc_node[r]);
        double *d = c->data + n_out * n_chan * r;
        if (cfg->overload_in == r + 1) {
            /* the faulty hit alone (extra) and the others (d): its force is scaled later */
            size_t a = 0;
            while (a < n_p && !(p[a].start_s >= (double)fault * cfg->hit_period_s))
                a++;
            size_t b = a;
            while (b < n_p && p[b].start_s < (double)(fault + 1) * cfg->hit_period_s)
                b++;
            ema_simulate_pulse rest[65 + 1];
            size_t n_rest = 0;
            for (size_t q = 0; q < n_p; q++)
                if (q < a || q >= b)
                    rest[n_rest++] = p[q];
            st = acquire(m, exc, resp, n_resp, rest, n_rest, fs_os, M, h, D, h2, D2, x, n_os, d, n_out,
                         err);
            if (!st)
                st = acquire(m, exc, resp, n_resp, p + a, b - a, fs_os, M, h, D, h2, D2, x, n_os, extra,
                             n_out, err);
            for (size_t k = 0; k < n_out * n_chan; k++)
                d[k] += extra[k];
            ov_first = c->pulse_first[r] + a;
            ov_count = b - a;
        } else {
            st = acquire(m, exc, resp, n_resp, p, n_p, fs_os, M, h, D, h2, D2, x, n_os, d, n_out, err);
        }
        if (st)
            break;
        /* noise: relative to each channel's RMS over the response windows */
        double *sigma = c->noise_rms + n_chan * r;
        if (isfinite(cfg->snr_db)) {
            double ratio = pow(10, -cfg->snr_db / 20);
            double smin = INFINITY;
            for (size_t ch = 0; ch < n_chan; ch++) {
                double ss = 0;
                size_t cnt = 0;
                for (size_t q = 0; q < n_p; q++) {
                    if (q > 0 && p[q].start_s - p[q - 1].start_s < 0.05)
                        continue; /* a rebound belongs to the window of its hit */
                    size_t k0 = (size_t)ceil(p[q].start_s * cfg->fs_hz);
                    size_t k1 = k0 + (size_t)(cfg->noise_window_s * cfg->fs_hz);
                    for (size_t k = k0; k < k1 && k < n_out; k++, cnt++)
                        ss += d[k + ch * n_out] * d[k + ch * n_out];
                }
                sigma[ch] = cnt ? sqrt(ss / (double)cnt) * ratio : 0;
                if (ch > 0 && sigma[ch] > 0)
                    smin = fmin(smin, sigma[ch]);
            }
            for (size_t ch = 1; ch < n_chan; ch++)
                if (sigma[ch] == 0 && isfinite(smin))
                    sigma[ch] = smin;
            for (size_t ch = 0; ch < n_chan; ch++)
                for (size_t k = 0; k < n_out; k++)
                    d[k + ch * n_out] += sigma[ch] * rng_normal(&g);
        }
    }
    if (!st) {
        for (size_t ch = 0; ch < n_chan; ch++) {
            double peak = 0;
            for (size_t r = 0; r < n_rec; r++) {
                const double *d = c->data + n_out * (ch + n_chan * r);
                for (size_t k = 0; k < n_out; k++)
                    peak = fmax(peak, fabs(d[k]));
            }
            c->scale[ch] = peak > 0 ? nice_up(cfg->headroom * peak) : 1.0;
        }
        if (cfg->overload_in) {
            double worst = 0;
            for (size_t ch = 0; ch < n_chan; ch++)
                for (size_t k = 0; k < n_out; k++)
                    worst = fmax(worst, fabs(extra[k + ch * n_out]) / c->scale[ch]);
            double gain = worst > 0 ? cfg->overload_factor / worst : 1;
            double *d = c->data + n_out * n_chan * (cfg->overload_in - 1);
            for (size_t k = 0; k < n_out * n_chan; k++)
                d[k] += (gain - 1) * extra[k];
            for (size_t q = 0; q < ov_count; q++)
                c->pulses[ov_first + q].peak_n *= gain;
        }
    }
    free(resp), free(h), free(h2), free(x), free(extra);
    if (st) {
        ema_simulate_campaign_free(c);
        return st;
    }
    *out = c;
    return EMA_OK;
}

/* ---- campaign files ---- */

static sf_count_t vio_len(void *u)
{
    FILE *fp = u;
    long pos = ftell(fp);
    fseek(fp, 0, SEEK_END);
    long end = ftell(fp);
    fseek(fp, pos, SEEK_SET);
    return end;
}
static sf_count_t vio_seek(sf_count_t off, int whence, void *u)
{
    FILE *fp = u;
    if (fseek(fp, (long)off, whence) != 0)
        return -1;
    return ftell(fp);
}
static sf_count_t vio_read(void *ptr, sf_count_t n, void *u)
{
    return (sf_count_t)fread(ptr, 1, (size_t)n, u);
}
static sf_count_t vio_write(const void *ptr, sf_count_t n, void *u)
{
    return (sf_count_t)fwrite(ptr, 1, (size_t)n, u);
}
static sf_count_t vio_tell(void *u)
{
    return ftell(u);
}

/* One recording as 24-bit FLAC, through an ema_outfile. */
static ema_status write_flac(const ema_simulate_campaign *c, size_t r, const char *path,
                             ema_error *err)
{
    ema_outfile of;
    ema_status st = ema_outfile_open(&of, path, err);
    if (st)
        return st;
    SF_VIRTUAL_IO vio = {vio_len, vio_seek, vio_read, vio_write, vio_tell};
    SF_INFO info;
    memset(&info, 0, sizeof info);
    info.samplerate = (int)c->fs_hz;
    info.channels = (int)c->n_chan;
    info.format = SF_FORMAT_FLAC | SF_FORMAT_PCM_24;
    SNDFILE *sf = sf_open_virtual(&vio, SFM_WRITE, &info, of.fp);
    if (!sf) {
        ema_outfile_abort(&of);
        return ema_fail(err, EMA_EIO, "%s: cannot write FLAC: %s", path, sf_strerror(NULL));
    }
    enum { CHUNK = 4096 };
    int *buf = ema_calloc((size_t)CHUNK * c->n_chan, sizeof(int));
    if (!buf) {
        sf_close(sf);
        ema_outfile_abort(&of);
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    }
    const double *d = c->data + c->n_samples * c->n_chan * r;
    int bad = 0;
    for (size_t k0 = 0; k0 < c->n_samples && !bad; k0 += CHUNK) {
        size_t nk = c->n_samples - k0 < CHUNK ? c->n_samples - k0 : CHUNK;
        for (size_t k = 0; k < nk; k++)
            for (size_t ch = 0; ch < c->n_chan; ch++) {
                /* libsndfile's int is the full 32-bit scale: a 24-bit code sits in the top bits */
                int32_t q = ema_simulate_quantise(d[k0 + k + ch * c->n_samples], c->scale[ch]);
                buf[k * c->n_chan + ch] = (int)((uint32_t)q << 8);
            }
        bad = sf_writef_int(sf, buf, (sf_count_t)nk) != (sf_count_t)nk;
    }
    free(buf);
    if (sf_close(sf) != 0 || bad) {
        ema_outfile_abort(&of);
        return ema_fail(err, EMA_EIO, "%s: FLAC write failed", path);
    }
    return ema_outfile_commit(&of, err);
}

static json_t *campaign_json(const ema_simulate_campaign *c)
{
    json_t *root = json_object();
    json_object_set_new(root, "format", json_string("ema-campaign-1"));
    json_object_set_new(root, "name", json_string(c->name));
    json_object_set_new(root, "frf_type", json_string("accelerance"));
    json_t *pts = json_array();
    for (size_t i = 0; i < c->n_points; i++) {
        const ema_point *p = &c->points[i];
        json_t *o = json_object();
        json_object_set_new(o, "node", json_integer(p->node));
        json_object_set_new(o, "label", json_string(p->label));
        if (p->part[0])
            json_object_set_new(o, "part", json_string(p->part));
        if (isfinite(p->angle_deg))
            json_object_set_new(o, "angle_deg", json_real(p->angle_deg));
        json_object_set_new(o, "direction", json_string(ema_direction_name(p->direction)));
        json_array_append_new(pts, o);
    }
    json_object_set_new(root, "points", pts);
    json_t *chs = json_array();
    for (size_t ch = 0; ch < c->n_chan; ch++) {
        json_t *o = json_object();
        json_object_set_new(o, "channel", json_integer((json_int_t)ch + 1));
        json_object_set_new(o, "quantity", json_string(ch == 0 ? "force" : "acceleration"));
        json_object_set_new(o, "unit", json_string(ch == 0 ? "N" : "m/s^2"));
        if (ch > 0)
            json_object_set_new(o, "node", json_integer(c->resp_node[ch - 1]));
        json_object_set_new(o, "scale", json_real(c->scale[ch]));
        json_array_append_new(chs, o);
    }
    json_object_set_new(root, "channels", chs);
    json_t *recs = json_array();
    for (size_t r = 0; r < c->n_rec; r++) {
        const ema_point *p = NULL;
        for (size_t i = 0; i < c->n_points; i++)
            if (c->points[i].node == c->exc_node[r])
                p = &c->points[i];
        char file[64];
        snprintf(file, sizeof file, "hits/%s.flac", p ? p->label : "");
        json_t *o = json_object();
        json_object_set_new(o, "file", json_string(file));
        json_object_set_new(o, "excitation_node", json_integer(c->exc_node[r]));
        json_array_append_new(recs, o);
    }
    json_object_set_new(root, "recordings", recs);
    const ema_simulate_config *g = &c->cfg;
    json_t *pr = json_object();
    json_object_set_new(pr, "band_hz", json_pack("[f, f]", g->band_hz[0], g->band_hz[1]));
    json_object_set_new(pr, "estimator", json_string("H1"));
    json_object_set_new(pr, "trigger_level", json_real(g->trigger_level));
    json_object_set_new(pr, "pretrigger_s", json_real(g->pretrigger_s));
    json_object_set_new(pr, "block_s", json_real(g->block_s));
    json_object_set_new(pr, "force_window_s", json_real(g->force_window_s));
    json_object_set_new(pr, "exp_window_end", json_real(g->exp_window_end));
    json_object_set_new(root, "processing", pr);
    return root;
}

static void path_join(char *buf, size_t cap, const char *a, const char *b)
{
    snprintf(buf, cap, "%s/%s", a, b);
}

ema_status ema_simulate_write(const ema_simulate_campaign *c, const char *dir,
                              const ema_mode_set *truth, int (*cancel)(void *user), void *user,
                              ema_error *err)
{
    if (!dir || !dir[0] || strlen(dir) > 3500)
        return ema_fail(err, EMA_EINVAL, "output folder: expected a path of 1..3500 characters");
    char label[256][32];
    if (c->n_rec > 256)
        return ema_fail(err, EMA_EINVAL, "%zu recordings: at most 256 can be written", c->n_rec);
    for (size_t r = 0; r < c->n_rec; r++) {
        label[r][0] = '\0';
        for (size_t i = 0; i < c->n_points; i++)
            if (c->points[i].node == c->exc_node[r])
                ema_strlcpy(label[r], c->points[i].label, sizeof label[r]);
        if (!label_ok(label[r]))
            return ema_fail(err, EMA_EINVAL, "recording %zu: label \"%s\" cannot name a file",
                            r + 1, label[r]);
    }
    struct stat sb;
    int made_dir = 0;
    if (stat(dir, &sb) != 0) {
        if (mkdir(dir, 0777) != 0)
            return ema_fail(err, EMA_EIO, "%s: cannot create folder: %s", dir, strerror(errno));
        made_dir = 1;
    } else if (!S_ISDIR(sb.st_mode)) {
        return ema_fail(err, EMA_EIO, "%s: exists and is not a folder", dir);
    }
    char stage[4096], stage_hits[4200], path[4400], final_path[4400];
    snprintf(stage, sizeof stage, "%s/.tmp-simulate.%ld", dir, (long)getpid());
    snprintf(stage_hits, sizeof stage_hits, "%s/hits", stage);
    ema_status st = EMA_OK;
    size_t n_written = 0;
    int have_truth = 0, have_campaign = 0;
    if (mkdir(stage, 0777) != 0 || mkdir(stage_hits, 0777) != 0) {
        st = ema_fail(err, EMA_EIO, "%s: cannot create folder: %s", stage, strerror(errno));
        goto cleanup;
    }
    for (size_t r = 0; r < c->n_rec; r++) {
        if (cancel && cancel(user)) {
            st = ema_fail(err, EMA_EIO, "%s: interrupted", dir);
            goto cleanup;
        }
        snprintf(path, sizeof path, "%s/%s.flac", stage_hits, label[r]);
        st = write_flac(c, r, path, err);
        if (st)
            goto cleanup;
        n_written = r + 1;
    }
    if (truth) {
        path_join(path, sizeof path, stage, "truth.json");
        st = ema_modes_write(path, truth, err);
        if (st)
            goto cleanup;
        have_truth = 1;
    }
    {
        json_t *root = campaign_json(c);
        path_join(path, sizeof path, stage, "campaign.json");
        st = root ? ema_json_write(path, root, err) : ema_fail(err, EMA_ENOMEM, "out of memory");
        json_decref(root);
        if (st)
            goto cleanup;
        have_campaign = 1;
    }
    if (cancel && cancel(user)) {
        st = ema_fail(err, EMA_EIO, "%s: interrupted", dir);
        goto cleanup;
    }
    /* move into place: recordings, truth, and the campaign file last */
    path_join(final_path, sizeof final_path, dir, "hits");
    if (mkdir(final_path, 0777) != 0 && errno != EEXIST) {
        st = ema_fail(err, EMA_EIO, "%s: cannot create folder: %s", final_path, strerror(errno));
        goto cleanup;
    }
    for (size_t r = 0; r < c->n_rec; r++) {
        snprintf(path, sizeof path, "%s/%s.flac", stage_hits, label[r]);
        snprintf(final_path, sizeof final_path, "%s/hits/%s.flac", dir, label[r]);
        if (rename(path, final_path) != 0) {
            st = ema_fail(err, EMA_EIO, "%s: cannot move into place: %s", final_path,
                          strerror(errno));
            goto cleanup;
        }
    }
    n_written = 0;
    if (have_truth) {
        path_join(path, sizeof path, stage, "truth.json");
        path_join(final_path, sizeof final_path, dir, "truth.json");
        if (rename(path, final_path) != 0) {
            st = ema_fail(err, EMA_EIO, "%s: cannot move into place: %s", final_path,
                          strerror(errno));
            goto cleanup;
        }
        have_truth = 0;
    }
    path_join(path, sizeof path, stage, "campaign.json");
    path_join(final_path, sizeof final_path, dir, "campaign.json");
    if (rename(path, final_path) != 0) {
        st = ema_fail(err, EMA_EIO, "%s: cannot move into place: %s", final_path, strerror(errno));
        goto cleanup;
    }
    have_campaign = 0;
    made_dir = 0;
cleanup:
    for (size_t r = 0; r < n_written; r++) {
        snprintf(path, sizeof path, "%s/%s.flac", stage_hits, label[r]);
        unlink(path);
    }
    if (have_truth) {
        path_join(path, sizeof path, stage, "truth.json");
        unlink(path);
    }
    if (have_campaign) {
        path_join(path, sizeof path, stage, "campaign.json");
        unlink(path);
    }
    rmdir(stage_hits);
    rmdir(stage);
    if (made_dir) {
        path_join(path, sizeof path, dir, "hits");
        rmdir(path);
        rmdir(dir);
    }
    return st;
}
