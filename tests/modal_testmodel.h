/* Analytic modal models for the identification tests: FRFs of known poles and mass-normalised
 * real shapes, with complex Gaussian noise at a chosen signal-to-noise ratio. */
#ifndef EMA_MODAL_TESTMODEL_H
#define EMA_MODAL_TESTMODEL_H

#include <complex.h>
#include <math.h>
#include <string.h>
#include "ema_test.h"
#include "ema.h"

#define TM_MAX_MODES 8
#define TM_MAX_DOF 8

typedef struct test_model {
    size_t n_modes;
    double f_hz[TM_MAX_MODES];        /* undamped natural frequencies */
    double zeta[TM_MAX_MODES];        /* damping ratios */
    size_t n_resp, n_ref;             /* responses are nodes 1..n_resp */
    int ref_node[4];                  /* reference nodes (among the responses) */
    double phi[TM_MAX_MODES][TM_MAX_DOF]; /* mass-normalised shapes at nodes 1..n_resp */
} test_model;

/* Six modes in 20..330 Hz, a pair 0.5 % apart, damping 0.5 to 2 %; 6 responses, 2 references.
 * Shapes grow with sqrt(damping) so that every resonance peak has about the same height and the
 * signal-to-noise ratio means the same for every mode. */
static inline test_model tm_default(void)
{
    test_model m;
    memset(&m, 0, sizeof m);
    const double f[] = {55.3, 91.2, 91.656, 152.7, 211.9, 281.4};
    const double z[] = {0.005, 0.007, 0.009, 0.012, 0.016, 0.02};
    m.n_modes = 6;
    m.n_resp = 6;
    m.n_ref = 2;
    m.ref_node[0] = 1;
    m.ref_node[1] = 4;
    for (size_t r = 0; r < m.n_modes; r++) {
        m.f_hz[r] = f[r];
        m.zeta[r] = z[r];
        for (size_t i = 0; i < m.n_resp; i++)
            m.phi[r][i] = 0.35 * sqrt(z[r] / z[0]) * (sin((double)(r + 1) * M_PI * ((double)i + 0.7) / 6.3) +
                                  0.3 * cos(1.7 * (double)(r * 3 + i) + 0.4));
    }
    return m;
}

static inline double complex tm_pole(const test_model *m, size_t r)
{
    double wn = 2 * M_PI * m->f_hz[r], z = m->zeta[r];
    return -z * wn + I * wn * sqrt(1 - z * z);
}

/* FRF set of the model: n_freq lines from f0_hz, spacing df_hz, of the given type; FRF of
 * response i and reference q at index i + q n_resp. tau_s > 0: the responses carry an
 * exponential window exp(-t/tau) (every pole moves left by 1/tau, residues unchanged).
 * snr_db > 0: complex Gaussian noise with rms = rms(FRF over the lines) 10^(-snr/20). */
static inline ema_frf_set *tm_make(const test_model *m, double f0_hz, double df_hz,
                                   size_t n_freq, ema_frf_type type, double snr_db, double tau_s,
                                   uint64_t seed)
{
    ema_frf_set *s = NULL;
    size_t nf = m->n_resp * m->n_ref;
    if (ema_frf_set_alloc(&s, n_freq, nf, 0, NULL))
        return NULL;
    s->f0_hz = f0_hz;
    s->df_hz = df_hz;
    s->type = type;
    s->exp_window_tau_s = tau_s;
    uint64_t st = seed;
    int q = type == EMA_FRF_ACCELERANCE ? 2 : type == EMA_FRF_MOBILITY ? 1 : 0;
    for (size_t b = 0; b < m->n_ref; b++)
        for (size_t i = 0; i < m->n_resp; i++) {
            size_t c = i + b * m->n_resp;
            int jr = m->ref_node[b] - 1;
            s->resp_node[c] = (int)i + 1;
            s->ref_node[c] = m->ref_node[b];
            s->resp_dir[c] = EMA_DIR_AXIAL;
            s->ref_dir[c] = EMA_DIR_AXIAL;
            double pw = 0;
            for (size_t k = 0; k < n_freq; k++) {
                double w = 2 * M_PI * (f0_hz + (double)k * df_hz);
                double complex iw = I * w, h = 0, g = 1;
                for (int e = 0; e < q; e++)
                    g *= iw;
                for (size_t r = 0; r < m->n_modes; r++) {
                    double complex lam = tm_pole(m, r);
                    double complex R = m->phi[r][i] * m->phi[r][jr] / (2 * I * cimag(lam));
                    if (tau_s > 0)
                        lam -= 1.0 / tau_s;
                    h += R / (iw - lam) + conj(R) / (iw - conj(lam));
                }
                h *= g;
                s->h[k + c * n_freq] = h;
                pw += creal(h * conj(h));
            }
            if (snr_db > 0) {
                double sd = sqrt(pw / (double)n_freq) * pow(10, -snr_db / 20) / sqrt(2.0);
                for (size_t k = 0; k < n_freq; k++)
                    s->h[k + c * n_freq] +=
                        sd * (ema_test_randn(&st) + I * ema_test_randn(&st));
            }
        }
    return s;
}

/* Index of the mode of ms nearest in frequency to f_hz. */
static inline size_t tm_nearest(const ema_mode_set *ms, double f_hz)
{
    size_t best = 0;
    for (size_t k = 1; k < ms->n_modes; k++)
        if (fabs(ms->modes[k].frequency_hz - f_hz) < fabs(ms->modes[best].frequency_hz - f_hz))
            best = k;
    return best;
}

/* MAC of an identified shape (over ms's DOFs) with the model's real shape r. */
static inline double tm_mac(const test_model *m, size_t r, const ema_mode_set *ms, size_t k)
{
    double complex t[TM_MAX_DOF], e[TM_MAX_DOF];
    for (size_t j = 0; j < ms->n_dof; j++) {
        t[j] = m->phi[r][ms->dof_node[j] - 1];
        e[j] = ms->modes[k].shape[j];
    }
    return ema_modal_mac(t, e, ms->n_dof);
}

#endif
