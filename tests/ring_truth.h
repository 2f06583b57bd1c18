/* Virtual ring tests made by the independent generator (tests/gen/ringgen.c, $EMA_RINGGEN) and
 * their truth (truth.csv: every mode of every wavenumber), for the identification tests and the
 * benchmark: which lines are separated, and how many of them an identified mode set finds. */
#ifndef EMA_RING_TRUTH_H
#define EMA_RING_TRUTH_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "ema.h"

#define RT_MAX_LINES 2048

typedef struct ring_truth {
    size_t n;
    double f_hz[RT_MAX_LINES];  /* undamped natural frequency of each mode (doublets once) */
    double zeta[RT_MAX_LINES];  /* damping ratio */
    int n_wave[RT_MAX_LINES];   /* circumferential wavenumber */
    int family[RT_MAX_LINES];   /* 0 same-direction, 1 opposite-direction */
} ring_truth;

/* Run the generator: "$EMA_RINGGEN ARGS" with its output sent to /dev/null. Returns 0 on
 * success, -1 when EMA_RINGGEN is not set or the run fails. */
static inline int ring_generate(const char *args)
{
    const char *gen = getenv("EMA_RINGGEN");
    if (!gen)
        return -1;
    char cmd[2048];
    snprintf(cmd, sizeof cmd, "'%s' %s >/dev/null 2>&1", gen, args);
    return system(cmd) == 0 ? 0 : -1;
}

/* Read DIR/truth.csv (family,n,frequency_hz,damping_ratio,tread_amplitude,sidewall_amplitude).
 * Returns 0, or -1 when the file is missing or malformed. */
static inline int ring_truth_read(const char *dir, ring_truth *t)
{
    char path[1024], line[512];
    snprintf(path, sizeof path, "%s/truth.csv", dir);
    FILE *fp = fopen(path, "r");
    if (!fp)
        return -1;
    t->n = 0;
    int ok = fgets(line, sizeof line, fp) != NULL;
    while (ok && t->n < RT_MAX_LINES && fgets(line, sizeof line, fp)) {
        char fam[64];
        int n;
        double f, z;
        if (sscanf(line, "%63[^,],%d,%lf,%lf", fam, &n, &f, &z) != 4) {
            ok = 0;
            break;
        }
        t->f_hz[t->n] = f;
        t->zeta[t->n] = z;
        t->n_wave[t->n] = n;
        t->family[t->n] = strncmp(fam, "opposite", 8) == 0;
        t->n++;
    }
    fclose(fp);
    return ok && t->n > 0 ? 0 : -1;
}

/* Line i is separated when its half-power band f (1 +- zeta) overlaps that of no other line:
 * |f_i - f_j| > zeta_i f_i + zeta_j f_j for every j != i. */
static inline int ring_separated(const ring_truth *t, size_t i)
{
    for (size_t j = 0; j < t->n; j++)
        if (j != i && fabs(t->f_hz[i] - t->f_hz[j]) <= t->zeta[i] * t->f_hz[i] + t->zeta[j] * t->f_hz[j])
            return 0;
    return 1;
}

/* Score of a mode set against the separated lines in [lo, hi] Hz: a line is found when a mode
 * lies within ftol (relative) in frequency and dtol (relative) in damping. Spurious modes: those
 * in [lo, hi] farther from every line than their own half-power half-width zeta f (noise, not a
 * mode standing for a group of unresolved lines); off_line: farther than 0.5 % from every line. */
typedef struct ring_score {
    size_t lines, found, spurious, off_line, in_band;
    double worst_f, worst_d; /* worst relative errors among the found lines */
} ring_score;

static inline ring_score ring_score_modes(const ring_truth *t, const ema_mode_set *ms, double lo,
                                          double hi, double ftol, double dtol)
{
    ring_score s;
    memset(&s, 0, sizeof s);
    for (size_t i = 0; i < t->n; i++) {
        if (t->f_hz[i] < lo || t->f_hz[i] > hi || !ring_separated(t, i))
            continue;
        s.lines++;
        double bf = INFINITY, bd = 0;
        for (size_t k = 0; k < ms->n_modes; k++) {
            double fe = fabs(ms->modes[k].frequency_hz - t->f_hz[i]) / t->f_hz[i];
            double de = fabs(ms->modes[k].damping_ratio - t->zeta[i]) / t->zeta[i];
            if (fe <= ftol && de <= dtol && fe < bf)
                bf = fe, bd = de;
        }
        if (isfinite(bf)) {
            s.found++;
            if (bf > s.worst_f)
                s.worst_f = bf;
            if (bd > s.worst_d)
                s.worst_d = bd;
        }
    }
    for (size_t k = 0; k < ms->n_modes; k++) {
        double f = ms->modes[k].frequency_hz, near = INFINITY;
        if (f < lo || f > hi)
            continue;
        s.in_band++;
        for (size_t i = 0; i < t->n; i++)
            if (fabs(f - t->f_hz[i]) < near)
                near = fabs(f - t->f_hz[i]);
        s.spurious += near > ms->modes[k].damping_ratio * f;
        s.off_line += near > 0.005 * f;
    }
    return s;
}

/* Distinct lines in [lo, hi] Hz (more than rel from every other line) and how many of them have
 * a mode within ftol; *n_lines receives the count of distinct lines. */
static inline size_t ring_distinct_found(const ring_truth *t, const ema_mode_set *ms, double lo,
                                         double hi, double rel, double ftol, size_t *n_lines)
{
    size_t nl = 0, found = 0;
    for (size_t i = 0; i < t->n; i++) {
        if (t->f_hz[i] < lo || t->f_hz[i] > hi)
            continue;
        int distinct = 1;
        for (size_t j = 0; j < t->n && distinct; j++)
            if (j != i && fabs(t->f_hz[i] - t->f_hz[j]) <= rel * t->f_hz[i])
                distinct = 0;
        if (!distinct)
            continue;
        nl++;
        for (size_t k = 0; k < ms->n_modes; k++)
            if (fabs(ms->modes[k].frequency_hz - t->f_hz[i]) <= ftol * t->f_hz[i]) {
                found++;
                break;
            }
    }
    *n_lines = nl;
    return found;
}

/* The default LSCE identification (orders 2..60, automatic selection, LSFD) of the FRFs in
 * uff_path. Returns 0 with *out set, else -1 with the error in msg. */
static inline int ring_lsce_modes(const char *uff_path, ema_mode_set **out, char *msg, size_t cap)
{
    ema_frf_set *s = NULL;
    ema_stab_diagram *d = NULL;
    ema_lsfd_result *fit = NULL;
    double complex *lam = NULL;
    size_t n = 0;
    ema_error err;
    int rc = -1;
    *out = NULL;
    if (!ema_uff_read_frf_set(uff_path, &s, &err) && !ema_lsce_poles(s, NULL, &d, &err) &&
        !ema_stab_select(d, NULL, &lam, &n, &err) && !ema_lsfd_fit(s, NULL, lam, n, 1, &fit, &err) &&
        !ema_modal_modes(s, fit, "lsce", out, &err))
        rc = 0;
    else
        snprintf(msg, cap, "%s", err.detail);
    ema_lsfd_result_free(fit);
    free(lam);
    ema_stab_diagram_free(d);
    ema_frf_set_free(s);
    return rc;
}

/* Remove what the generator (and the test) wrote into dir, then dir. */
static inline void ring_remove_dir(const char *dir)
{
    static const char *const files[] = {"frf.uff", "truth.csv", "truth.json", "params.json",
                                        "campaign.json", "frf-ema.uff"};
    char path[1200];
    for (size_t k = 0; k < sizeof files / sizeof files[0]; k++) {
        snprintf(path, sizeof path, "%s/%s", dir, files[k]);
        remove(path);
    }
    for (int k = 1; k <= 99; k++) {
        snprintf(path, sizeof path, "%s/hits/T%02d.wav", dir, k);
        remove(path);
    }
    snprintf(path, sizeof path, "%s/hits", dir);
    remove(path);
    remove(dir);
}

#endif
