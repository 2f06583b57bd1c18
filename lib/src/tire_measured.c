/* Measured-mode tables for the tire model identification: the CSV table, ema-modes-1 files and
 * the classification of mode shapes into (family, wavenumber) (docs/tire-fit.md). */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jansson.h>

#include "ema/tire_fit.h"
#include "internal.h"

/* ---- measured modes ---- */

static const char *const family_names[] = {"same-direction", "opposite-direction"};

const char *ema_tire_family_name(ema_tire_family family)
{
    if (family == EMA_TIRE_FAMILY_SAME || family == EMA_TIRE_FAMILY_OPPOSITE)
        return family_names[family];
    return "unknown";
}

int ema_tire_family_parse(const char *name, ema_tire_family *family)
{
    if (!name)
        return -1;
    if (strcmp(name, "same-direction") == 0 || strcmp(name, "same") == 0) {
        *family = EMA_TIRE_FAMILY_SAME;
        return 0;
    }
    if (strcmp(name, "opposite-direction") == 0 || strcmp(name, "opposite") == 0) {
        *family = EMA_TIRE_FAMILY_OPPOSITE;
        return 0;
    }
    return -1;
}

ema_status ema_tire_measured_alloc(ema_tire_measured **out, size_t n_modes, ema_error *err)
{
    *out = NULL;
    ema_tire_measured *m = ema_calloc(1, sizeof *m);
    if (!m)
        return ema_fail(err, EMA_ENOMEM, "measured modes: out of memory");
    if (n_modes) {
        m->modes = ema_calloc(n_modes, sizeof *m->modes);
        if (!m->modes) {
            free(m);
            return ema_fail(err, EMA_ENOMEM, "measured modes: out of memory");
        }
    }
    m->n_modes = n_modes;
    for (size_t i = 0; i < n_modes; i++) {
        m->modes[i].order = (int)i + 1;
        m->modes[i].family = EMA_TIRE_FAMILY_UNKNOWN;
        m->modes[i].n = -1;
        m->modes[i].damping_ratio = NAN;
        m->modes[i].frequency_uncertainty_hz = NAN;
        m->modes[i].n_tread_points = 0;
        m->modes[i].pattern_angle_deg = NAN;
        m->modes[i].band_hz[0] = m->modes[i].band_hz[1] = 0.0;
    }
    *out = m;
    return EMA_OK;
}

void ema_tire_measured_free(ema_tire_measured *m)
{
    if (!m)
        return;
    free(m->modes);
    free(m);
}

/* Trim blanks and one pair of double quotes, in place. */
static char *trim(char *s)
{
    while (isspace((unsigned char)*s))
        s++;
    size_t n = strlen(s);
    while (n && isspace((unsigned char)s[n - 1]))
        s[--n] = '\0';
    if (n >= 2 && s[0] == '"' && s[n - 1] == '"') {
        s[n - 1] = '\0';
        s++;
    }
    return s;
}

#define CSV_MAX_FIELDS 32

static int split_csv(char *line, char **fields)
{
    int n = 0;
    char *p = line;
    for (;;) {
        char *c = strchr(p, ',');
        if (n >= CSV_MAX_FIELDS)
            return -1;
        if (c)
            *c = '\0';
        fields[n++] = trim(p);
        if (!c)
            break;
        p = c + 1;
    }
    return n;
}

static int parse_double(const char *s, double *v)
{
    char *end;
    errno = 0;
    if (!*s)
        return -1;
    *v = strtod(s, &end);
    return (*end || errno || !isfinite(*v)) ? -1 : 0;
}

static int parse_int(const char *s, long *v)
{
    char *end;
    errno = 0;
    if (!*s)
        return -1;
    *v = strtol(s, &end, 10);
    return (*end || errno) ? -1 : 0;
}

static ema_status read_csv(FILE *fp, const char *path, ema_tire_measured **out, ema_error *err)
{
    enum { C_ORDER, C_FAMILY, C_SECTIONS, C_FREQ, C_DAMP, C_UNC, C_N };
    static const char *const names[C_N] = {"order", "family", "sections", "frequency_hz",
                                           "damping_pct", "frequency_uncertainty_hz"};
    int col[C_N] = {-1, -1, -1, -1, -1, -1};
    int n_cols = 0;
    char line[4096];
    char *fields[CSV_MAX_FIELDS];
    long lineno = 0;
    size_t cap = 0, n = 0;
    ema_tire_measured_mode *rows = NULL;
    ema_status st = EMA_OK;
    int have_header = 0;
    while (fgets(line, sizeof line, fp)) {
        lineno++;
        size_t len = strlen(line);
        if (len == sizeof line - 1 && line[len - 1] != '\n' && !feof(fp)) {
            st = ema_fail(err, EMA_EFORMAT, "%s: line %ld: longer than %zu characters", path,
                          lineno, sizeof line - 2);
            goto fail;
        }
        char *t = trim(line);
        if (!*t || *t == '#')
            continue;
        int nf = split_csv(t, fields);
        if (nf < 0) {
            st = ema_fail(err, EMA_EFORMAT, "%s: line %ld: more than %d fields", path, lineno,
                          CSV_MAX_FIELDS);
            goto fail;
        }
        if (!have_header) {
            for (int i = 0; i < nf; i++)
                for (int c = 0; c < C_N; c++)
                    if (strcmp(fields[i], names[c]) == 0) {
                        if (col[c] >= 0) {
                            st = ema_fail(err, EMA_EFORMAT, "%s: line %ld: column %s appears "
                                          "twice", path, lineno, names[c]);
                            goto fail;
                        }
                        col[c] = i;
                    }
            if (col[C_FAMILY] < 0 || col[C_SECTIONS] < 0 || col[C_FREQ] < 0) {
                st = ema_fail(err, EMA_EFORMAT,
                              "%s: line %ld: header: expected the columns family, sections and "
                              "frequency_hz (optionally order, damping_pct, "
                              "frequency_uncertainty_hz)", path, lineno);
                goto fail;
            }
            n_cols = nf;
            have_header = 1;
            continue;
        }
        if (nf != n_cols) {
            st = ema_fail(err, EMA_EFORMAT, "%s: line %ld: %d fields: expected %d as in the "
                          "header", path, lineno, nf, n_cols);
            goto fail;
        }
        ema_tire_measured_mode m;
        m.order = (int)n + 1;
        m.damping_ratio = NAN;
        m.frequency_uncertainty_hz = NAN;
        m.n_tread_points = 0;
        m.pattern_angle_deg = NAN;
        m.band_hz[0] = m.band_hz[1] = 0.0;
        const char *fs = fields[col[C_FAMILY]];
        if (ema_tire_family_parse(fs, &m.family) != 0) {
            st = ema_fail(err, EMA_EFORMAT, "%s: line %ld: family \"%s\": expected "
                          "same-direction or opposite-direction", path, lineno, fs);
            goto fail;
        }
        long iv;
        const char *ss = fields[col[C_SECTIONS]];
        if (parse_int(ss, &iv) != 0 || iv < 0 || iv > EMA_TIRE_MAX_N) {
            st = ema_fail(err, EMA_EFORMAT, "%s: line %ld: sections \"%s\": expected an integer "
                          "0..%d", path, lineno, ss, EMA_TIRE_MAX_N);
            goto fail;
        }
        m.n = (int)iv;
        const char *fq = fields[col[C_FREQ]];
        if (parse_double(fq, &m.frequency_hz) != 0 || !(m.frequency_hz > 0)) {
            st = ema_fail(err, EMA_EFORMAT, "%s: line %ld: frequency_hz \"%s\": expected a number "
                          "> 0", path, lineno, fq);
            goto fail;
        }
        if (col[C_DAMP] >= 0 && fields[col[C_DAMP]][0]) {
            double d;
            const char *ds = fields[col[C_DAMP]];
            if (parse_double(ds, &d) != 0 || d < 0 || d >= 100) {
                st = ema_fail(err, EMA_EFORMAT, "%s: line %ld: damping_pct \"%s\": expected a "
                              "number in [0, 100) or empty", path, lineno, ds);
                goto fail;
            }
            m.damping_ratio = d / 100.0;
        }
        if (col[C_UNC] >= 0 && fields[col[C_UNC]][0]) {
            const char *us = fields[col[C_UNC]];
            if (parse_double(us, &m.frequency_uncertainty_hz) != 0 ||
                !(m.frequency_uncertainty_hz > 0)) {
                st = ema_fail(err, EMA_EFORMAT, "%s: line %ld: frequency_uncertainty_hz \"%s\": "
                              "expected a number > 0 or empty", path, lineno, us);
                goto fail;
            }
        }
        if (col[C_ORDER] >= 0) {
            const char *os = fields[col[C_ORDER]];
            if (parse_int(os, &iv) != 0 || iv < 1 || iv > 1000000) {
                st = ema_fail(err, EMA_EFORMAT, "%s: line %ld: order \"%s\": expected an integer "
                              ">= 1", path, lineno, os);
                goto fail;
            }
            m.order = (int)iv;
        }
        if (n == cap) {
            size_t nc = cap ? 2 * cap : 32;
            ema_tire_measured_mode *nr = realloc(rows, nc * sizeof *nr);
            if (!nr) {
                st = ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
                goto fail;
            }
            rows = nr, cap = nc;
        }
        rows[n++] = m;
    }
    if (ferror(fp)) {
        st = ema_fail(err, EMA_EIO, "%s: read error", path);
        goto fail;
    }
    if (!have_header) {
        st = ema_fail(err, EMA_ENODATA, "%s: empty: expected a header line and mode rows", path);
        goto fail;
    }
    if (n == 0) {
        st = ema_fail(err, EMA_ENODATA, "%s: no mode rows after the header", path);
        goto fail;
    }
    ema_tire_measured *tab;
    if ((st = ema_tire_measured_alloc(&tab, n, err)))
        goto fail;
    memcpy(tab->modes, rows, n * sizeof *rows);
    free(rows);
    *out = tab;
    return EMA_OK;
fail:
    free(rows);
    return st;
}

ema_status ema_tire_measured_read(const char *path, ema_tire_measured **out, ema_error *err)
{
    *out = NULL;
    if (!path)
        return ema_fail(err, EMA_EINVAL, "measured modes: NULL path");
    int is_stdin = strcmp(path, "-") == 0;
    FILE *fp = is_stdin ? stdin : fopen(path, "rb");
    if (!fp)
        return ema_fail(err, EMA_EIO, "%s: cannot open: %s", path, strerror(errno));
    int c;
    do
        c = getc(fp);
    while (c != EOF && isspace(c));
    if (c != EOF)
        ungetc(c, fp);
    ema_status st;
    if (c == '{') {
        if (is_stdin)
            return ema_fail(err, EMA_EINVAL, "-: an ema-modes-1 file must be given by name");
        fclose(fp);
        ema_mode_set *set;
        if ((st = ema_modes_read(path, &set, err)))
            return st;
        st = ema_tire_measured_from_modes(set, out, err);
        ema_mode_set_free(set);
        if (st) {
            ema_error_prefix(err, "%s", path);
            return st;
        }
        if ((st = ema_tire_measured_read_uncertainty(*out, path, err))) {
            ema_tire_measured_free(*out);
            *out = NULL;
        }
        return st;
    }
    st = read_csv(fp, path, out, err);
    if (!is_stdin)
        fclose(fp);
    return st;
}

/* v (Hz) into the modes of m of order idx. */
static void set_uncertainty(ema_tire_measured *m, long idx, double v)
{
    for (size_t i = 0; i < m->n_modes; i++)
        if (m->modes[i].order == idx)
            m->modes[i].frequency_uncertainty_hz = v;
}

ema_status ema_tire_measured_read_uncertainty(ema_tire_measured *m, const char *path,
                                              ema_error *err)
{
    if (!m || !path)
        return ema_fail(err, EMA_EINVAL, "frequency uncertainties: NULL argument");
    json_error_t je;
    json_t *root = json_load_file(path, 0, &je);
    if (!root)
        return ema_fail(err, EMA_EFORMAT, "%s: line %d: %s", path, je.line, je.text);
    json_t *modes = json_object_get(root, "modes");
    ema_status st = EMA_OK;
    if (!json_is_array(modes)) {
        st = ema_fail(err, EMA_EFORMAT, "%s: modes: expected an array (ema-modes-1)", path);
        goto done;
    }
    for (size_t k = 0; k < json_array_size(modes); k++) {
        json_t *o = json_array_get(modes, k), *u = json_object_get(o, "frequency_uncertainty_hz");
        if (!u || json_is_null(u))
            continue;
        double v = json_is_number(u) ? json_number_value(u) : NAN;
        if (!(v > 0) || !isfinite(v)) {
            st = ema_fail(err, EMA_EFORMAT, "%s: modes[%zu].frequency_uncertainty_hz: expected a "
                          "number > 0 (Hz) or null", path, k);
            goto done;
        }
        json_t *ji = json_object_get(o, "index");
        set_uncertainty(m, json_is_integer(ji) ? (long)json_integer_value(ji) : (long)k + 1, v);
    }
done:
    json_decref(root);
    return st;
}

void ema_tire_measured_uncertainty_from_modes(ema_tire_measured *m, const ema_mode_set *set)
{
    for (size_t k = 0; m && set && k < set->n_modes; k++) {
        double v = set->modes[k].frequency_uncertainty_hz;
        if (v > 0 && isfinite(v))
            set_uncertainty(m, set->modes[k].index, v);
    }
}

/* ---- classification of mode shapes ---- */

typedef struct shape_dof {
    double complex u;  /* shape coefficient with the direction sign applied (+radial) */
    double theta;      /* angle, rad */
} shape_dof;

ema_status ema_tire_mode_classify(const ema_mode_set *set, size_t k, int n_max,
                                  ema_tire_classification *out, ema_error *err)
{
    ema_tire_classification c = {EMA_TIRE_FAMILY_UNKNOWN, -1, 0.0, NAN, 0, 0, NAN};
    if (out)
        *out = c;
    if (!set || !out)
        return ema_fail(err, EMA_EINVAL, "classification: NULL argument");
    if (k >= set->n_modes)
        return ema_fail(err, EMA_EINVAL, "classification: mode %zu: the set has %zu modes", k,
                        set->n_modes);
    const ema_mode *mode = &set->modes[k];
    shape_dof *tr = ema_calloc(set->n_dof, sizeof *tr), *sw = ema_calloc(set->n_dof, sizeof *sw);
    if (!tr || !sw) {
        free(tr), free(sw);
        return ema_fail(err, EMA_ENOMEM, "classification: out of memory");
    }
    int nt = 0, ns = 0;
    double complex z = 0.0;
    for (size_t j = 0; j < set->n_dof; j++) {
        int dir = set->dof_dir[j];
        if (dir != EMA_DIR_RADIAL && dir != -EMA_DIR_RADIAL)
            continue;
        const ema_point *pt = ema_mode_set_point(set, set->dof_node[j]);
        if (!pt || !isfinite(pt->angle_deg))
            continue;
        double complex u = mode->shape[j] * (dir > 0 ? 1.0 : -1.0);
        shape_dof d = {u, pt->angle_deg * (M_PI / 180.0)};
        if (strcmp(pt->part, "tread") == 0)
            tr[nt++] = d;
        else if (strcmp(pt->part, "sidewall") == 0)
            sw[ns++] = d;
        else
            continue;
        z += u * u;
    }
    c.n_tread = nt;
    c.n_sidewall = ns;
    ema_status st = EMA_OK;
    if (nt < 3) {
        st = ema_fail(err, EMA_ENODATA, "mode %d: %d tread radial DOFs with an angle: expected at "
                      "least 3", mode->index, nt);
        goto done;
    }
    /* the most real form: rotate by half the phase of sum u^2 */
    double complex rot = cexp(-0.5 * I * carg(z));
    double energy = 0.0;
    for (int j = 0; j < nt; j++) {
        tr[j].u = creal(tr[j].u * rot);
        energy += creal(tr[j].u) * creal(tr[j].u);
    }
    for (int j = 0; j < ns; j++)
        sw[j].u = creal(sw[j].u * rot);
    if (!(energy > 0)) {
        st = ema_fail(err, EMA_ENODATA, "mode %d: zero shape at the tread", mode->index);
        goto done;
    }
    int lim = (nt - 1) / 2;
    if (n_max <= 0 || n_max > lim)
        n_max = lim;
    if (n_max > EMA_TIRE_MAX_N)
        n_max = EMA_TIRE_MAX_N;
    /* DFT over the tread angles; energy share of harmonic n of a real signal:
     * n = 0: |c0|^2 / (N sum w^2); n > 0: 2 |cn|^2 / (N sum w^2) */
    double best = -1.0;
    double complex cbest = 0.0;
    for (int n = 0; n <= n_max; n++) {
        double complex cn = 0.0;
        for (int j = 0; j < nt; j++)
            cn += creal(tr[j].u) * cexp(-I * (double)n * tr[j].theta);
        double share = (n == 0 ? 1.0 : 2.0) * creal(cn * conj(cn)) / ((double)nt * energy);
        if (share > best) {
            best = share;
            c.n = n;
            cbest = cn;
        }
    }
    c.harmonic_fraction = best > 1.0 ? 1.0 : best;
    if (c.n > 0) { /* sum w_j e^{-i n theta_j} of cos(n (theta - phi)) has the phase -n phi */
        double period = 360.0 / c.n, phi = -carg(cbest) * (180.0 / M_PI) / c.n;
        c.pattern_angle_deg = fmod(fmod(phi, period) + period, period);
        if (c.pattern_angle_deg >= period * (1.0 - 1e-12))
            c.pattern_angle_deg = 0.0;
    }
    /* tread harmonic at the sidewall angles, and the least-squares sidewall/tread ratio */
    double amp = (c.n == 0 ? 1.0 : 2.0) * cabs(cbest) / nt, sww = 0.0, swv = 0.0;
    for (int j = 0; j < ns; j++) {
        double w = (c.n == 0 ? 1.0 : 2.0) * creal(cbest * cexp(I * (double)c.n * sw[j].theta)) / nt;
        sww += w * w;
        swv += w * creal(sw[j].u);
    }
    if (ns > 0 && sww > 0.01 * ns * amp * amp) {
        c.sidewall_ratio = swv / sww;
        c.family = c.sidewall_ratio > 0 ? EMA_TIRE_FAMILY_SAME : EMA_TIRE_FAMILY_OPPOSITE;
    }
done:
    *out = c;
    free(tr), free(sw);
    return st;
}

/* MAC of two shapes over the set's tread radial DOFs. */
static double tread_mac(const ema_mode_set *set, const ema_mode *a, const ema_mode *b)
{
    double complex ab = 0;
    double aa = 0, bb = 0;
    for (size_t j = 0; j < set->n_dof; j++) {
        const ema_point *pt = ema_mode_set_point(set, set->dof_node[j]);
        int dir = set->dof_dir[j];
        if (!pt || strcmp(pt->part, "tread") != 0 ||
            (dir != EMA_DIR_RADIAL && dir != -EMA_DIR_RADIAL))
            continue;
        ab += conj(a->shape[j]) * b->shape[j];
        aa += creal(a->shape[j] * conj(a->shape[j]));
        bb += creal(b->shape[j] * conj(b->shape[j]));
    }
    return aa > 0 && bb > 0 ? creal(ab * conj(ab)) / (aa * bb) : 0.0;
}

/* Family and wavenumber of every mode of a set: from its shape where that works (modes whose
 * tread shape has no single harmonic get none), else from the mode's own fields. A tread of N
 * points samples wavenumbers up to N/2 only: n and N - n have the same pattern on it. Both
 * families' frequencies grow with n, so of two modes of one family classified into one n whose
 * tread patterns are alike (MAC over the tread > 0.5: not the two members of a doublet, which
 * are orthogonal), the higher in frequency is given N - n if it lies at or above the family's
 * modes of n <= N/2 (else it keeps n: a second mode of that n); a third gets none. The same
 * order rules out modes whose family came out wrong: a mode of n >= 2 whose frequency is more
 * than 1 % out of order against others of its family (n >= 2; rim and hub motion moves n = 0
 * and 1 alone) loses its labels, the worst first. fam, wn: n_modes entries (wn -1 = none).
 * Returns the number of modes with a family and a wavenumber. */
static size_t classify_all(const ema_mode_set *set, ema_tire_family *fam, int *wn)
{
    const size_t nm = set->n_modes;
    int *nt = ema_calloc(nm ? nm : 1, sizeof *nt);
    for (size_t k = 0; k < nm; k++) {
        const ema_mode *mo = &set->modes[k];
        fam[k] = EMA_TIRE_FAMILY_UNKNOWN;
        wn[k] = -1;
        if (!(isfinite(mo->frequency_hz) && mo->frequency_hz > 0))
            continue;
        ema_tire_classification c;
        ema_status cs = ema_tire_mode_classify(set, k, 0, &c, NULL);
        if (cs == EMA_OK && c.n >= 0 && c.harmonic_fraction < EMA_TIRE_MIN_HARMONIC_FRACTION)
            continue; /* no single harmonic: the mixed shape of modes not resolved */
        if (cs == EMA_OK && c.family != EMA_TIRE_FAMILY_UNKNOWN && c.n >= 0) {
            fam[k] = c.family;
            wn[k] = c.n;
            if (nt)
                nt[k] = c.n_tread;
        } else if (mo->n >= 0 && ema_tire_family_parse(mo->family, &fam[k]) == 0) {
            wn[k] = mo->n;
        }
        if (fam[k] == EMA_TIRE_FAMILY_UNKNOWN || wn[k] < 0 || wn[k] > EMA_TIRE_MAX_N)
            fam[k] = EMA_TIRE_FAMILY_UNKNOWN, wn[k] = -1;
    }
    /* Folding and order, in order of frequency (insertion sort of the indices; sets are
     * small). The shapes' own labels are fam0/wn0; active modes take part. */
    size_t *ord = ema_calloc(nm ? nm : 1, sizeof *ord);
    ema_tire_family *fam0 = ema_calloc(nm ? nm : 1, sizeof *fam0);
    int *wn0 = ema_calloc(nm ? nm : 1, sizeof *wn0);
    unsigned char *active = ema_calloc(nm ? nm : 1, 1);
    int *lowerc = ema_calloc(nm ? nm : 1, sizeof *lowerc);
    size_t n_ok = 0;
    if (!nt || !ord || !fam0 || !wn0 || !active || !lowerc) { /* out of memory: no folding */
        for (size_t k = 0; k < nm; k++)
            n_ok += wn[k] >= 0;
        free(nt), free(ord), free(fam0), free(wn0), free(active), free(lowerc);
        return n_ok;
    }
    for (size_t k = 0; k < nm; k++) {
        size_t j = k;
        while (j > 0 && set->modes[ord[j - 1]].frequency_hz > set->modes[k].frequency_hz) {
            ord[j] = ord[j - 1];
            j--;
        }
        ord[j] = k;
        fam0[k] = fam[k], wn0[k] = wn[k], active[k] = wn[k] >= 0;
    }
    /* one pole found twice (in both patterns of its harmonic: same family and n, alike tread
     * shapes, frequencies within 0.05 %) is one mode: the later copy leaves. The two members of
     * a split doublet are orthogonal and stay; aliased wavenumbers near the sidewall resonance
     * (n and N - n, alike on the tread) are further apart. */
    for (size_t q = 1; q < nm; q++) {
        size_t k = ord[q];
        double fk = set->modes[k].frequency_hz;
        for (size_t p = q; p-- > 0 && active[k];) {
            size_t j = ord[p];
            if (fk - set->modes[j].frequency_hz > 5e-4 * fk)
                break;
            if (active[j] && fam0[j] == fam0[k] && wn0[j] == wn0[k] &&
                tread_mac(set, &set->modes[j], &set->modes[k]) > 0.8) {
                active[k] = 0;
                wn[k] = -1;
            }
        }
    }
    for (;;) {
        /* folding: of two alike modes of one family and n, the higher is N - n when it lies at
         * or above the family's other modes of n <= N/2 (else it is a second mode of that n, as
         * the rim mode that a flexible rim adds to n = 1); a third gets none */
        double f_top[2] = {0, 0}; /* per family (active modes have one) */
        for (size_t q = 0; q < nm; q++) {
            size_t k = ord[q];
            lowerc[k] = 0;
            if (!active[k])
                continue;
            for (size_t p = 0; p < q && nt[k] > 0; p++) {
                size_t j = ord[p];
                lowerc[k] += active[j] && fam0[j] == fam0[k] && nt[j] == nt[k] &&
                             wn0[j] == wn0[k] &&
                             tread_mac(set, &set->modes[j], &set->modes[k]) > 0.5;
            }
            if (lowerc[k] == 0 && 2 * wn0[k] <= nt[k])
                f_top[fam0[k]] = fmax(f_top[fam0[k]], set->modes[k].frequency_hz);
        }
        for (size_t k = 0; k < nm; k++) {
            int N = nt[k];
            fam[k] = fam0[k], wn[k] = active[k] ? wn0[k] : -1;
            if (wn[k] < 0 || lowerc[k] == 0)
                continue;
            if (lowerc[k] == 1 && 2 * wn0[k] < N && N - wn0[k] <= EMA_TIRE_MAX_N &&
                set->modes[k].frequency_hz >= 0.99 * f_top[fam0[k]])
                wn[k] = N - wn0[k];
            else if (lowerc[k] >= 2)
                fam[k] = EMA_TIRE_FAMILY_UNKNOWN, wn[k] = -1;
        }
        /* order: within a family the frequency grows with n (n >= 2: rim and hub motion moves
         * n = 0 and 1 alone); the mode that breaks it by more than 1 % against the most others
         * of its family (a weak shape whose family came out wrong) leaves, and the folding is
         * done again without it */
        size_t worst = SIZE_MAX, worst_v = 0;
        for (size_t k = 0; k < nm; k++) {
            if (wn[k] < 2)
                continue;
            size_t v = 0;
            double fk = set->modes[k].frequency_hz;
            for (size_t j = 0; j < nm; j++) {
                if (j == k || wn[j] < 2 || fam[j] != fam[k])
                    continue;
                double fj = set->modes[j].frequency_hz;
                v += (wn[j] < wn[k] && fj > 1.01 * fk) || (wn[j] > wn[k] && 1.01 * fj < fk);
            }
            if (v > worst_v)
                worst_v = v, worst = k;
        }
        if (worst == SIZE_MAX)
            break;
        active[worst] = 0;
    }
    for (size_t k = 0; k < nm; k++) {
        if (wn[k] < 0)
            fam[k] = EMA_TIRE_FAMILY_UNKNOWN;
        n_ok += wn[k] >= 0;
    }
    free(nt), free(ord), free(fam0), free(wn0), free(active), free(lowerc);
    return n_ok;
}

size_t ema_tire_modes_classify(ema_mode_set *set)
{
    size_t nm = set->n_modes, n_ok = 0;
    ema_tire_family *fam = ema_calloc(nm ? nm : 1, sizeof *fam);
    int *wn = ema_calloc(nm ? nm : 1, sizeof *wn);
    if (fam && wn) {
        n_ok = classify_all(set, fam, wn);
        for (size_t k = 0; k < nm; k++) {
            ema_mode *m = &set->modes[k];
            if (wn[k] >= 0) {
                ema_strlcpy(m->family, ema_tire_family_name(fam[k]), sizeof m->family);
                m->n = wn[k];
            } else {
                m->family[0] = '\0';
                m->n = -1;
            }
        }
    }
    free(fam);
    free(wn);
    return n_ok;
}

ema_status ema_tire_measured_from_modes(const ema_mode_set *set, ema_tire_measured **out,
                                        ema_error *err)
{
    *out = NULL;
    if (!set)
        return ema_fail(err, EMA_EINVAL, "measured modes: NULL mode set");
    ema_tire_measured *tab;
    ema_status st = ema_tire_measured_alloc(&tab, set->n_modes, err);
    if (st)
        return st;
    size_t nm = set->n_modes;
    ema_tire_family *fam = ema_calloc(nm ? nm : 1, sizeof *fam);
    int *wn = ema_calloc(nm ? nm : 1, sizeof *wn);
    if (!fam || !wn) {
        free(fam), free(wn);
        ema_tire_measured_free(tab);
        return ema_fail(err, EMA_ENOMEM, "measured modes: out of memory");
    }
    classify_all(set, fam, wn);
    size_t n = 0;
    for (size_t k = 0; k < nm; k++) {
        const ema_mode *mo = &set->modes[k];
        if (wn[k] < 0)
            continue;
        ema_tire_measured_mode *m = &tab->modes[n++];
        m->order = mo->index;
        m->family = fam[k];
        m->n = wn[k];
        m->frequency_hz = mo->frequency_hz;
        m->damping_ratio = isfinite(mo->damping_ratio) && mo->damping_ratio >= 0 &&
                                   mo->damping_ratio < 1
                               ? mo->damping_ratio
                               : NAN;
        m->band_hz[0] = set->band_hz[0];
        m->band_hz[1] = set->band_hz[1];
        ema_tire_classification cl;
        if (ema_tire_mode_classify(set, k, 0, &cl, NULL) == EMA_OK && cl.n >= 0) {
            m->n_tread_points = cl.n_tread;
            m->pattern_angle_deg = cl.n == wn[k] ? cl.pattern_angle_deg : NAN;
        }
    }
    free(fam);
    free(wn);
    tab->n_modes = n;
    if (n == 0) {
        ema_tire_measured_free(tab);
        return ema_fail(err, EMA_ENODATA,
                        "none of the %zu modes could be classified into a family and a wavenumber "
                        "(tread and sidewall radial DOFs with angles are needed)", set->n_modes);
    }
    *out = tab;
    return EMA_OK;
}
