/* ringgen: an independent virtual hammer test of a continuous tire, for the tests.
 *
 * Written apart from the library (it links neither libema nor its headers), so that the chain
 * can be tested on data that `ema simulate` did not make: the model is the closed form of the
 * continuous ring (tread: beam with bending stiffness EI and tension T; sidewall: spring k1 to a
 * mass m_s, spring k2 to the fixed rim; optionally a circumferential shear stiffness G_s between
 * neighbouring sidewall points), with every wavenumber n = 0..n_max, so that the modes that 34
 * points cannot tell apart (n, P - n, P + n, ...) and the crowd of same-direction modes below the
 * sidewall resonance are all in the data. Damping is modal and not proportional (one law per
 * family). The recordings are synthesised in the frequency domain: the closed-form transform of
 * each half-sine hit times the FRF, inverse transformed over a record long enough for every mode
 * to die out, through an ideal anti-aliasing filter shared by every channel.
 *
 *   ringgen campaign -o DIR [options]   DIR/campaign.json, DIR/hits/Tkk.wav (float WAV, SI units),
 *                                       DIR/truth.csv, DIR/truth.json, DIR/params.json
 *   ringgen frf -o DIR [options]        DIR/frf.uff (UFF 58, accelerance, noise added, rim FRFs
 *                                       exactly zero), DIR/campaign.json (geometry), truth files
 *
 * Run `ringgen --help` for the options.  Only libm, libsndfile and FFTW are used. */
#include <complex.h>
#include <fftw3.h>
#include <errno.h>
#include <math.h>
#include <sndfile.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

typedef struct {
    /* model, per unit length of the belt */
    double R_m, mt, ms, EI, T, k1, k2, Gs;
    /* damping laws: linear in frequency between two anchors, clamped */
    double zs_lo, zs_hi, zo_lo, zo_hi;
    int n_max;
    /* test */
    int points, hits, seed, want_sidewall, want_rim, band_given;
    double fs_hz, period_s, pulse_ms, force_n, snr_db, lead_s, band_lo, band_hi;
    /* frf mode */
    double df_hz, f_lo_hz, f_hi_hz;
    /* truth */
    double truth_f_max_hz;
    const char *out;
} config;

typedef struct {
    int n, family;          /* family 0 same-direction, 1 opposite-direction */
    double w_rad, zeta;     /* undamped natural frequency, damping ratio */
    double W, V;            /* mass-normalised tread and sidewall amplitude of the cos member */
} mode;

static void die(const char *what, const char *detail)
{
    fprintf(stderr, "ringgen: %s%s%s\n", what, detail ? ": " : "", detail ? detail : "");
    exit(1);
}

/* ---- random numbers: splitmix64 + Box-Muller ---- */
typedef struct { uint64_t s; int have; double spare; } rng;
static uint64_t rng_u64(rng *r)
{
    uint64_t z = (r->s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}
static double rng_uniform(rng *r) { return ((double)(rng_u64(r) >> 11) + 0.5) / 9007199254740992.0; }
static double rng_gauss(rng *r)
{
    if (r->have) { r->have = 0; return r->spare; }
    double u = rng_uniform(r), v = rng_uniform(r), m = sqrt(-2.0 * log(u));
    r->spare = m * sin(2.0 * M_PI * v);
    r->have = 1;
    return m * cos(2.0 * M_PI * v);
}

/* ---- the closed form ---- */
static double zeta_law(const config *c, int family, double f_hz)
{
    double lo = family ? c->zo_lo : c->zs_lo, hi = family ? c->zo_hi : c->zs_hi;
    double f0 = family ? 175.0 : 50.0, f1 = family ? 300.0 : 175.0;
    double x = (f_hz - f0) / (f1 - f0);
    if (x < 0) x = 0;
    if (x > 1) x = 1;
    return lo + (hi - lo) * x;
}

/* Both modes of wavenumber n. */
static void ring_modes(const config *c, int n, mode out[2])
{
    double q = n / c->R_m;
    double Ktt = c->EI * q * q * q * q + c->T * q * q + c->k1;
    double Kss = c->k1 + c->k2 + c->Gs * q * q;
    double a = Ktt / c->mt, d = Kss / c->ms, cc = c->k1 * c->k1 / (c->mt * c->ms);
    double hi = 0.5 * (a + d) + sqrt(0.25 * (a - d) * (a - d) + cc);
    double lo = (a * d - cc) / hi;
    double w2[2] = {lo, hi};
    for (int f = 0; f < 2; f++) {
        double r = c->k1 / (Kss - w2[f] * c->ms); /* V / W */
        /* int_0^{2 pi} (m_t W^2 + m_s V^2) cos^2(n theta) R dtheta = 1 */
        double len = (n == 0 ? 2.0 : 1.0) * M_PI * c->R_m;
        double W = 1.0 / sqrt(len * (c->mt + c->ms * r * r));
        out[f].n = n;
        out[f].family = f;
        out[f].w_rad = sqrt(w2[f]);
        out[f].zeta = zeta_law(c, f, out[f].w_rad / (2 * M_PI));
        out[f].W = W;
        out[f].V = W * r;
    }
}

/* Per-harmonic receptance factor of one mode at angular frequency w. */
static double complex modal_term(const mode *m, double w)
{
    return 1.0 / (m->w_rad * m->w_rad - w * w + 2.0 * I * m->zeta * m->w_rad * w);
}

/* The receptances (m/N) at tread 0 deg and sidewall 0 deg for a unit force on the tread at angle
 * theta_e: sum over n of the doublet's W^2 cos(n theta_e) (tread) and W V cos(n theta_e). */
static void receptance(const mode *modes, int n_modes, double w, double theta_e,
                       double complex *h_tread, double complex *h_side)
{
    double complex ht = 0, hs = 0;
    for (int k = 0; k < n_modes; k++) {
        const mode *m = &modes[k];
        double complex t = modal_term(m, w) * cos(m->n * theta_e);
        ht += m->W * m->W * t;
        hs += m->W * m->V * t;
    }
    *h_tread = ht;
    *h_side = hs;
}

/* Continuous Fourier transform (e^{-i w t}) of a half-sine pulse of peak F and length Tc at t0. */
static double complex half_sine_ft(double F, double Tc, double t0, double w)
{
    double a = M_PI / Tc;
    double complex v;
    if (fabs(w - a) < 1e-9 * a)
        v = -I * Tc / 2.0;
    else
        v = a * (1.0 + cexp(-I * w * Tc)) / (a * a - w * w);
    return F * v * cexp(-I * w * t0);
}

/* ---- output helpers ---- */
static FILE *open_out(const char *dir, const char *name, char *path, size_t cap)
{
    snprintf(path, cap, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    if (!f) die(path, strerror(errno));
    return f;
}

static double point_angle_deg(const config *c, int k) { return 360.0 * k / c->points; }

static void write_campaign(const config *c, int with_recordings)
{
    char path[4096];
    FILE *f = open_out(c->out, "campaign.json", path, sizeof path);
    fprintf(f, "{\n  \"format\": \"ema-campaign-1\",\n  \"name\": \"continuous ring, closed form "
               "(ringgen seed %d)\",\n  \"frf_type\": \"accelerance\",\n  \"points\": [\n", c->seed);
    for (int k = 0; k < c->points; k++)
        fprintf(f, "    {\"node\": %d, \"label\": \"T%02d\", \"part\": \"tread\", \"angle_deg\": %.13g, "
                   "\"direction\": \"radial\"},\n", k + 1, k + 1, point_angle_deg(c, k));
    fprintf(f, "    {\"node\": 101, \"label\": \"D\", \"part\": \"sidewall\", \"angle_deg\": 0, "
               "\"direction\": \"radial\"},\n");
    fprintf(f, "    {\"node\": 201, \"label\": \"R\", \"part\": \"rim\", \"angle_deg\": 0, "
               "\"direction\": \"radial\"}\n  ],\n");
    fprintf(f, "  \"channels\": [\n    {\"channel\": 1, \"quantity\": \"force\", \"unit\": \"N\", \"scale\": 1},\n");
    int ch = 2;
    fprintf(f, "    {\"channel\": %d, \"quantity\": \"acceleration\", \"unit\": \"m/s^2\", \"node\": 1, \"scale\": 1}",
            ch++);
    if (c->want_sidewall)
        fprintf(f, ",\n    {\"channel\": %d, \"quantity\": \"acceleration\", \"unit\": \"m/s^2\", \"node\": 101, "
                   "\"scale\": 1}", ch++);
    if (c->want_rim)
        fprintf(f, ",\n    {\"channel\": %d, \"quantity\": \"acceleration\", \"unit\": \"m/s^2\", \"node\": 201, "
                   "\"scale\": 1}", ch++);
    fprintf(f, "\n  ],\n  \"recordings\": [\n");
    for (int k = 0; k < c->points; k++)
        fprintf(f, "    {\"file\": \"hits/T%02d.wav\", \"excitation_node\": %d}%s\n", k + 1, k + 1,
                k + 1 < c->points ? "," : "");
    fprintf(f, "  ]");
    if (c->band_given)
        fprintf(f, ",\n  \"processing\": {\"band_hz\": [%.10g, %.10g]}", c->band_lo, c->band_hi);
    fprintf(f, "\n}\n");
    (void)with_recordings;
    if (fclose(f)) die(path, strerror(errno));
}

static int cmp_mode(const void *a, const void *b)
{
    const mode *x = a, *y = b;
    return (x->w_rad > y->w_rad) - (x->w_rad < y->w_rad);
}

/* truth.csv: every mode below truth_f_max_hz (all wavenumbers); truth.json (ema-modes-1): the
 * cos members of wavenumber <= P/2 below truth_f_max_hz, shapes over the campaign's points. */
static void write_truth(const config *c, const mode *modes, int n_modes)
{
    char path[4096];
    mode *s = malloc(sizeof *s * (size_t)n_modes);
    if (!s) die("out of memory", NULL);
    memcpy(s, modes, sizeof *s * (size_t)n_modes);
    qsort(s, (size_t)n_modes, sizeof *s, cmp_mode);
    FILE *f = open_out(c->out, "truth.csv", path, sizeof path);
    fprintf(f, "family,n,frequency_hz,damping_ratio,tread_amplitude,sidewall_amplitude\n");
    for (int k = 0; k < n_modes; k++) {
        double fh = s[k].w_rad / (2 * M_PI);
        if (fh > c->truth_f_max_hz) continue;
        fprintf(f, "%s,%d,%.12g,%.12g,%.12g,%.12g\n", s[k].family ? "opposite-direction" : "same-direction",
                s[k].n, fh, s[k].zeta, s[k].W, s[k].V);
    }
    if (fclose(f)) die(path, strerror(errno));

    f = open_out(c->out, "truth.json", path, sizeof path);
    fprintf(f, "{\"format\": \"ema-modes-1\", \"method\": \"closed-form\", \"frf_type\": \"receptance\", "
               "\"band_hz\": [0, %.10g], \"scaling\": \"mass-normalised\",\n \"points\": [\n", c->truth_f_max_hz);
    for (int k = 0; k < c->points; k++)
        fprintf(f, "  {\"node\": %d, \"label\": \"T%02d\", \"part\": \"tread\", \"angle_deg\": %.13g},\n", k + 1,
                k + 1, point_angle_deg(c, k));
    fprintf(f, "  {\"node\": 101, \"label\": \"D\", \"part\": \"sidewall\", \"angle_deg\": 0},\n"
               "  {\"node\": 201, \"label\": \"R\", \"part\": \"rim\", \"angle_deg\": 0}],\n \"modes\": [");
    int idx = 0;
    for (int k = 0; k < n_modes; k++) {
        double fh = s[k].w_rad / (2 * M_PI);
        if (fh > c->truth_f_max_hz || 2 * s[k].n > c->points) continue;
        fprintf(f, "%s\n  {\"index\": %d, \"frequency_hz\": %.12g, \"damping_ratio\": %.12g, \"family\": \"%s\", "
                   "\"n\": %d, \"shape\": [", idx ? "," : "", idx + 1, fh, s[k].zeta,
                s[k].family ? "opposite-direction" : "same-direction", s[k].n);
        for (int p = 0; p < c->points; p++)
            fprintf(f, "{\"node\": %d, \"re\": %.12g, \"im\": 0}, ", p + 1,
                    s[k].W * cos(s[k].n * 2 * M_PI * p / c->points));
        fprintf(f, "{\"node\": 101, \"re\": %.12g, \"im\": 0}, {\"node\": 201, \"re\": 0, \"im\": 0}]}", s[k].V);
        idx++;
    }
    fprintf(f, "]}\n");
    if (fclose(f)) die(path, strerror(errno));
    free(s);

    /* params.json: the truth as an ema-tire-1 file (modal damping per n up to 64) */
    f = open_out(c->out, "params.json", path, sizeof path);
    fprintf(f, "{\"format\": \"ema-tire-1\",\n \"geometry\": {\"outer_diameter_m\": 1.32, \"section_width_m\": 0.438, "
               "\"belt_radius_m\": %.12g, \"pressure_pa\": 790000},\n", c->R_m);
    fprintf(f, " \"tread_mass_kg_per_m\": %.12g, \"bending_stiffness_n_m2\": %.12g, \"tension_n\": %.12g,\n"
               " \"k1_n_per_m2\": %.12g, \"sidewall_mass_kg_per_m\": %.12g, \"k2_n_per_m2\": %.12g,\n",
            c->mt, c->EI, c->T, c->k1, c->ms, c->k2);
    if (c->Gs > 0)
        fprintf(f, " \"effect\": {\"name\": \"sidewall-shear-coupling\", \"sidewall_shear_n\": %.12g},\n", c->Gs);
    fprintf(f, " \"damping\": {\"model\": \"modal\", \"zeta0\": 0.03");
    for (int fam = 0; fam < 2; fam++) {
        fprintf(f, ", \"%s\": [", fam ? "zeta_opposite" : "zeta_same");
        for (int n = 0; n <= 64; n++) {
            mode m[2];
            ring_modes(c, n, m);
            fprintf(f, "%s%.10g", n ? ", " : "", m[fam].zeta);
        }
        fprintf(f, "]");
    }
    fprintf(f, "}}\n");
    if (fclose(f)) die(path, strerror(errno));
}

static mode *all_modes(const config *c, int *n_out)
{
    mode *m = malloc(sizeof *m * 2 * (size_t)(c->n_max + 1));
    if (!m) die("out of memory", NULL);
    for (int n = 0; n <= c->n_max; n++) ring_modes(c, n, &m[2 * n]);
    *n_out = 2 * (c->n_max + 1);
    return m;
}

/* ---- ringgen frf ---- */
static void uff58(FILE *f, int resp_node, int ref_node, int type, const double complex *h, int n, double f0, double df)
{
    fprintf(f, "%6d\n%6d\n", -1, 58);
    fprintf(f, "accelerance node %d / node %d\nringgen closed-form continuous ring\nNONE\nNONE\nNONE\n",
            resp_node, ref_node);
    fprintf(f, "%5d%10d%5d%10d %-10s%10d%4d %-10s%10d%4d\n", type, 1, 0, 0, "NONE", resp_node, 1, "NONE", ref_node, 1);
    fprintf(f, "%10d%10d%10d%13.5E%13.5E%13.5E\n", 6, n, 1, f0, df, 0.0);
    fprintf(f, "%10d%5d%5d%5d %-20s %-20s\n", 18, 0, 0, 0, "Frequency", "Hz");
    fprintf(f, "%10d%5d%5d%5d %-20s %-20s\n", 12, 1, 0, 0, "Acceleration", "m/s^2");
    fprintf(f, "%10d%5d%5d%5d %-20s %-20s\n", 13, 0, 1, 0, "Force", "N");
    fprintf(f, "%10d%5d%5d%5d %-20s %-20s\n", 0, 0, 0, 0, "NONE", "NONE");
    for (int k = 0; k < n; k++)
        fprintf(f, "%20.12E%20.12E%s", creal(h[k]), cimag(h[k]), (k % 2 == 1 || k == n - 1) ? "\n" : "");
    fprintf(f, "%6d\n", -1);
}

static void run_frf(const config *c)
{
    int n_modes;
    mode *modes = all_modes(c, &n_modes);
    int n_lines = (int)floor((c->f_hi_hz - c->f_lo_hz) / c->df_hz + 1e-9) + 1;
    double complex *ht = malloc(sizeof *ht * (size_t)n_lines), *hs = malloc(sizeof *hs * (size_t)n_lines),
                   *hr = calloc((size_t)n_lines, sizeof *hr);
    if (!ht || !hs || !hr) die("out of memory", NULL);
    char path[4096];
    FILE *f = open_out(c->out, "frf.uff", path, sizeof path);
    rng r = {(uint64_t)c->seed * 0x2545f4914f6cdd1dULL + 7, 0, 0};
    for (int p = 0; p < c->points; p++) {
        double th = 2 * M_PI * p / c->points;
        for (int k = 0; k < n_lines; k++) {
            double w = 2 * M_PI * (c->f_lo_hz + k * c->df_hz);
            receptance(modes, n_modes, w, th, &ht[k], &hs[k]);
            ht[k] *= -w * w; /* accelerance */
            hs[k] *= -w * w;
        }
        for (int resp = 0; resp < 2; resp++) {
            double complex *h = resp ? hs : ht;
            double e = 0;
            for (int k = 0; k < n_lines; k++) e += creal(h[k] * conj(h[k]));
            double sd = sqrt(e / n_lines) * pow(10.0, -c->snr_db / 20.0) / sqrt(2.0);
            if (isfinite(c->snr_db))
                for (int k = 0; k < n_lines; k++) h[k] += sd * (rng_gauss(&r) + I * rng_gauss(&r));
        }
        uff58(f, 1, p + 1, 4, ht, n_lines, c->f_lo_hz, c->df_hz);
        if (c->want_sidewall) uff58(f, 101, p + 1, 4, hs, n_lines, c->f_lo_hz, c->df_hz);
        if (c->want_rim) uff58(f, 201, p + 1, 4, hr, n_lines, c->f_lo_hz, c->df_hz);
    }
    if (fclose(f)) die(path, strerror(errno));
    write_campaign(c, 0);
    write_truth(c, modes, n_modes);
    free(ht);
    free(hs);
    free(hr);
    free(modes);
}

/* ---- ringgen campaign ---- */

/* Ideal anti-aliasing shared by every channel: 1 to 0.4 fs, raised-cosine to 0 at 0.5 fs. */
static double anti_alias(double f_hz, double fs_hz)
{
    double x = (f_hz / fs_hz - 0.4) / 0.1;
    if (x <= 0) return 1.0;
    if (x >= 1) return 0.0;
    return 0.5 * (1.0 + cos(M_PI * x));
}

static void run_campaign(const config *c)
{
    int n_modes;
    mode *all = all_modes(c, &n_modes);
    /* modes above the synthesis band only contribute their quasi-static part, which the ideal
     * anti-aliasing leaves; keep them all (the sum is cheap next to the transforms) */
    double rec_s = c->lead_s + c->hits * c->period_s;
    double slowest = 1e9;
    for (int k = 0; k < n_modes; k++)
        if (all[k].zeta * all[k].w_rad < slowest) slowest = all[k].zeta * all[k].w_rad;
    double tail_s = 30.0 / slowest; /* e^-30: 130 dB down before the transform wraps */
    int n_rec = (int)llround(rec_s * c->fs_hz);
    int n_fft = 1;
    while (n_fft < (int)((rec_s + tail_s) * c->fs_hz)) n_fft *= 2;
    int n_bins = n_fft / 2 + 1;
    double df = c->fs_hz / n_fft;

    /* the aliased harmonic sums G_m(w) = sum_{n mod P = +-m} of each response, once per line, so
     * that every recording costs P/2 + 1 terms a line */
    int P = c->points, n_harm = P / 2 + 1;
    double complex *G_t = malloc(sizeof *G_t * (size_t)n_harm * (size_t)n_bins);
    double complex *G_s = malloc(sizeof *G_s * (size_t)n_harm * (size_t)n_bins);
    if (!G_t || !G_s) die("out of memory", NULL);
    for (int b = 0; b < n_bins; b++) {
        double w = 2 * M_PI * b * df;
        double complex *gt = &G_t[(size_t)b * n_harm], *gs = &G_s[(size_t)b * n_harm];
        for (int m = 0; m < n_harm; m++) gt[m] = gs[m] = 0;
        if (anti_alias(b * df, c->fs_hz) == 0.0) continue;
        for (int k = 0; k < n_modes; k++) {
            int m = all[k].n % P;
            if (m > P / 2) m = P - m;
            double complex t = modal_term(&all[k], w) * (-w * w);
            gt[m] += all[k].W * all[k].W * t;
            gs[m] += all[k].W * all[k].V * t;
        }
    }

    char path[4096];
    snprintf(path, sizeof path, "%s/hits", c->out);
    if (mkdir(path, 0777) && errno != EEXIST) die(path, strerror(errno));
    int n_ch = 2 + c->want_sidewall + c->want_rim;
    double *x = fftw_malloc(sizeof *x * (size_t)n_fft);
    fftw_complex *X = fftw_malloc(sizeof *X * (size_t)n_bins);
    double complex *F = malloc(sizeof *F * (size_t)n_bins);
    double *chan = malloc(sizeof *chan * (size_t)n_rec * 3);
    float *frames = malloc(sizeof *frames * (size_t)n_rec * (size_t)n_ch);
    if (!x || !X || !F || !chan || !frames) die("out of memory", NULL);
    fftw_plan inv = fftw_plan_dft_c2r_1d(n_fft, X, x, FFTW_ESTIMATE);
    double *cosm = malloc(sizeof *cosm * (size_t)n_harm);
    if (!cosm) die("out of memory", NULL);

    for (int p = 0; p < P; p++) {
        rng r = {(uint64_t)c->seed * 1000003ULL + (uint64_t)p * 7919ULL + 1, 0, 0};
        double th = 2 * M_PI * p / P;
        for (int m = 0; m < n_harm; m++) cosm[m] = cos(m * th);
        /* hits: the force transform */
        for (int b = 0; b < n_bins; b++) F[b] = 0;
        for (int h = 0; h < c->hits; h++) {
            double t0 = c->lead_s + h * c->period_s + 0.02 * rng_uniform(&r);
            double Fp = c->force_n * (0.8 + 0.4 * rng_uniform(&r));
            double Tc = c->pulse_ms * 1e-3 * (0.9 + 0.2 * rng_uniform(&r));
            for (int b = 0; b < n_bins; b++) F[b] += half_sine_ft(Fp, Tc, t0, 2 * M_PI * b * df);
        }
        /* channels 0 force, 1 tread A, 2 sidewall D: X = A(f) H(f) F(f), x = df c2r(X) */
        for (int ch = 0; ch < 3; ch++) {
            if (ch == 2 && !c->want_sidewall) continue;
            for (int b = 0; b < n_bins; b++) {
                double complex H = 1.0;
                if (ch) {
                    const double complex *g = &(ch == 1 ? G_t : G_s)[(size_t)b * n_harm];
                    H = 0;
                    for (int m = 0; m < n_harm; m++) H += g[m] * cosm[m];
                }
                double complex v = anti_alias(b * df, c->fs_hz) * H * F[b];
                X[b] = v;
            }
            X[n_bins - 1] = 0; /* Nyquist */
            fftw_execute(inv);
            for (int i = 0; i < n_rec; i++) chan[(size_t)ch * n_rec + i] = x[i] * df;
        }
        /* noise: channel RMS during the responses over noise RMS = snr_db; the rim records only
         * the smallest response noise level */
        double sd[3] = {0, 0, 0};
        for (int ch = 0; ch < 3; ch++) {
            if (ch == 2 && !c->want_sidewall) continue;
            double e = 0;
            int cnt = 0;
            for (int h = 0; h < c->hits; h++) {
                int i0 = (int)((c->lead_s + h * c->period_s) * c->fs_hz), i1 = i0 + (int)(1.0 * c->fs_hz);
                for (int i = i0; i < i1 && i < n_rec; i++, cnt++) e += chan[(size_t)ch * n_rec + i] * chan[(size_t)ch * n_rec + i];
            }
            sd[ch] = isfinite(c->snr_db) ? sqrt(e / (cnt ? cnt : 1)) * pow(10.0, -c->snr_db / 20.0) : 0;
        }
        double sd_rim = sd[1];
        if (c->want_sidewall && sd[2] < sd_rim) sd_rim = sd[2];
        for (int i = 0; i < n_rec; i++) {
            float *fr = &frames[(size_t)i * n_ch];
            int o = 0;
            fr[o++] = (float)(chan[i] + sd[0] * rng_gauss(&r));
            fr[o++] = (float)(chan[(size_t)n_rec + i] + sd[1] * rng_gauss(&r));
            if (c->want_sidewall) fr[o++] = (float)(chan[2 * (size_t)n_rec + i] + sd[2] * rng_gauss(&r));
            if (c->want_rim) fr[o++] = (float)(sd_rim * rng_gauss(&r));
        }
        snprintf(path, sizeof path, "%s/hits/T%02d.wav", c->out, p + 1);
        SF_INFO info = {0};
        info.samplerate = (int)llround(c->fs_hz);
        info.channels = n_ch;
        info.format = SF_FORMAT_WAV | SF_FORMAT_FLOAT;
        SNDFILE *sf = sf_open(path, SFM_WRITE, &info);
        if (!sf) die(path, sf_strerror(NULL));
        if (sf_writef_float(sf, frames, n_rec) != n_rec) die(path, sf_strerror(sf));
        if (sf_close(sf)) die(path, "close failed");
    }
    fftw_destroy_plan(inv);
    fftw_free(x);
    fftw_free(X);
    free(F);
    free(chan);
    free(frames);
    free(cosm);
    free(G_t);
    free(G_s);
    write_campaign(c, 1);
    write_truth(c, all, n_modes);
    free(all);
}

/* ---- command line ---- */
static void usage(FILE *f)
{
    fputs("Usage: ringgen campaign|frf -o DIR [OPTIONS]\n"
          "An independent virtual rim-fixed hammer test of the continuous ring tire model\n"
          "(closed form, wavenumbers 0..n_max), for tests that must not rest on `ema simulate`.\n"
          "  campaign: DIR/campaign.json (no processing block unless --band), DIR/hits/Tkk.wav\n"
          "            (float WAV in N and m/s^2: force, tread 0 deg, sidewall 0 deg, rim)\n"
          "  frf:      DIR/frf.uff (UFF 58 ASCII accelerance, tread/sidewall/rim x P points, complex\n"
          "            noise at --snr-db below each FRF's RMS; rim FRFs exactly zero), DIR/campaign.json\n"
          "  both:     DIR/truth.csv (every mode <= --truth-max, all n), DIR/truth.json (ema-modes-1:\n"
          "            cos members with n <= P/2), DIR/params.json (ema-tire-1 of the truth)\n"
          "Model (per unit length; defaults: the GL073A parameters):\n"
          "  --radius M (0.63) --mt KG/M (20.15) --ms KG/M (8.07) --ei NM2 (170.2) --tension N (164241)\n"
          "  --k1 N/M2 (5.8e6) --k2 N/M2 (4.023e6) --gs N (0: no circumferential sidewall coupling)\n"
          "  --n-max N (400)  highest wavenumber kept\n"
          "  --zeta-same A:B (0.02:0.04) same-direction damping ratio at 50 and 175 Hz, linear, clamped\n"
          "  --zeta-opp A:B (0.022:0.035) opposite-direction damping ratio at 175 and 300 Hz\n"
          "Test:\n"
          "  --seed S (1) --snr-db X (45; inf = none) --points P (34) --no-sidewall --no-rim\n"
          "  --fs HZ (5120) --hits K (3) --period S (2.5) --lead S (0.3) --pulse-ms T (1.5) --force N (1000)\n"
          "  --band LO:HI   write a processing block with this band_hz (default: none)\n"
          "  frf only: --f-lo HZ (20) --f-hi HZ (320) --df HZ (0.5)\n"
          "  --truth-max HZ (400)\n", f);
}

static double num(const char *s, const char *opt)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end) {
        fprintf(stderr, "ringgen: %s: expected a number, got '%s'\n", opt, s);
        exit(2);
    }
    return v;
}

static void pair(const char *s, const char *opt, double *a, double *b)
{
    char buf[128];
    snprintf(buf, sizeof buf, "%s", s);
    char *colon = strchr(buf, ':');
    if (!colon) {
        fprintf(stderr, "ringgen: %s: expected A:B, got '%s'\n", opt, s);
        exit(2);
    }
    *colon = 0;
    *a = num(buf, opt);
    *b = num(colon + 1, opt);
}

int main(int argc, char **argv)
{
    config c = {.R_m = 0.63, .mt = 20.15, .ms = 8.07, .EI = 170.2, .T = 164241, .k1 = 5.8e6, .k2 = 4.023e6,
                .Gs = 0, .zs_lo = 0.02, .zs_hi = 0.04, .zo_lo = 0.022, .zo_hi = 0.035, .n_max = 400,
                .points = 34, .hits = 3, .seed = 1, .want_sidewall = 1, .want_rim = 1, .fs_hz = 5120,
                .period_s = 2.5, .pulse_ms = 1.5, .force_n = 1000, .snr_db = 45, .lead_s = 0.3,
                .df_hz = 0.5, .f_lo_hz = 20, .f_hi_hz = 320, .truth_f_max_hz = 400};
    if (argc >= 2 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"))) {
        usage(stdout);
        return 0;
    }
    if (argc < 2 || (strcmp(argv[1], "campaign") && strcmp(argv[1], "frf"))) {
        usage(stderr);
        return 2;
    }
    const char *mode_name = argv[1];
    for (int i = 2; i < argc; i++) {
        const char *o = argv[i];
        if (!strcmp(o, "--help")) { usage(stdout); return 0; }
        if (!strcmp(o, "--no-sidewall")) { c.want_sidewall = 0; continue; }
        if (!strcmp(o, "--no-rim")) { c.want_rim = 0; continue; }
        if (i + 1 >= argc) { fprintf(stderr, "ringgen: %s: missing value\n", o); return 2; }
        const char *v = argv[++i];
        if (!strcmp(o, "-o")) c.out = v;
        else if (!strcmp(o, "--radius")) c.R_m = num(v, o);
        else if (!strcmp(o, "--mt")) c.mt = num(v, o);
        else if (!strcmp(o, "--ms")) c.ms = num(v, o);
        else if (!strcmp(o, "--ei")) c.EI = num(v, o);
        else if (!strcmp(o, "--tension")) c.T = num(v, o);
        else if (!strcmp(o, "--k1")) c.k1 = num(v, o);
        else if (!strcmp(o, "--k2")) c.k2 = num(v, o);
        else if (!strcmp(o, "--gs")) c.Gs = num(v, o);
        else if (!strcmp(o, "--n-max")) c.n_max = (int)num(v, o);
        else if (!strcmp(o, "--zeta-same")) pair(v, o, &c.zs_lo, &c.zs_hi);
        else if (!strcmp(o, "--zeta-opp")) pair(v, o, &c.zo_lo, &c.zo_hi);
        else if (!strcmp(o, "--seed")) c.seed = (int)num(v, o);
        else if (!strcmp(o, "--snr-db")) c.snr_db = !strcmp(v, "inf") ? INFINITY : num(v, o);
        else if (!strcmp(o, "--points")) c.points = (int)num(v, o);
        else if (!strcmp(o, "--fs")) c.fs_hz = num(v, o);
        else if (!strcmp(o, "--hits")) c.hits = (int)num(v, o);
        else if (!strcmp(o, "--period")) c.period_s = num(v, o);
        else if (!strcmp(o, "--lead")) c.lead_s = num(v, o);
        else if (!strcmp(o, "--pulse-ms")) c.pulse_ms = num(v, o);
        else if (!strcmp(o, "--force")) c.force_n = num(v, o);
        else if (!strcmp(o, "--band")) { pair(v, o, &c.band_lo, &c.band_hi); c.band_given = 1; }
        else if (!strcmp(o, "--f-lo")) c.f_lo_hz = num(v, o);
        else if (!strcmp(o, "--f-hi")) c.f_hi_hz = num(v, o);
        else if (!strcmp(o, "--df")) c.df_hz = num(v, o);
        else if (!strcmp(o, "--truth-max")) c.truth_f_max_hz = num(v, o);
        else { fprintf(stderr, "ringgen: unknown option %s\n", o); return 2; }
    }
    if (!c.out) { fprintf(stderr, "ringgen: -o DIR is required\n"); return 2; }
    if (c.points < 1 || c.hits < 1 || c.n_max < 0 || c.fs_hz <= 0 || c.pulse_ms <= 0 || c.period_s <= 0 ||
        c.mt <= 0 || c.ms <= 0 || c.k1 <= 0 || c.k2 <= 0 || c.EI < 0 || c.T < 0 || c.Gs < 0 || c.R_m <= 0 ||
        c.df_hz <= 0 || c.f_hi_hz < c.f_lo_hz || c.f_lo_hz <= 0) {
        fprintf(stderr, "ringgen: a parameter is out of range\n");
        return 2;
    }
    if (mkdir(c.out, 0777) && errno != EEXIST) die(c.out, strerror(errno));
    if (!strcmp(mode_name, "frf")) run_frf(&c);
    else run_campaign(&c);
    return 0;
}
