/* The ema-modes-1 file: hand-written files read to the values they spell, round trips, and
 * every error path with its message. */
#include <complex.h>
#include <string.h>
#include <unistd.h>

#include "ema_test.h"
#include "ema.h"

static char tmpdir[256];

static int setup(void **state)
{
    (void)state;
    return ema_test_tmpdir(tmpdir, sizeof tmpdir) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    rmdir(tmpdir);
    return 0;
}

/* Write text to <tmpdir>/name; returns the path in buf. */
static const char *put(char *buf, size_t cap, const char *name, const char *text)
{
    snprintf(buf, cap, "%s/%s", tmpdir, name);
    FILE *fp = fopen(buf, "w");
    assert_non_null(fp);
    fputs(text, fp);
    fclose(fp);
    return buf;
}

static char *slurp(const char *path)
{
    FILE *fp = fopen(path, "rb");
    assert_non_null(fp);
    fseek(fp, 0, SEEK_END);
    long n = ftell(fp);
    rewind(fp);
    char *s = calloc((size_t)n + 1, 1);
    assert_non_null(s);
    assert_int_equal(fread(s, 1, (size_t)n, fp), (size_t)n);
    fclose(fp);
    return s;
}

static const char *example =
    "{\"format\": \"ema-modes-1\", \"method\": \"lsce\", \"frf_type\": \"accelerance\",\n"
    " \"band_hz\": [20, 320],\n"
    " \"points\": [{\"node\": 1, \"label\": \"T01\", \"part\": \"tread\", \"angle_deg\": 0.0,\n"
    "              \"direction\": \"radial\"},\n"
    "            {\"node\": 101, \"label\": \"S01\", \"part\": \"sidewall\", \"angle_deg\": 22.5,\n"
    "              \"direction\": \"radial\"}],\n"
    " \"future_key\": {\"nested\": [1, 2, 3]},\n"
    " \"modes\": [{\"index\": 1, \"frequency_hz\": 55.58, \"damping_ratio\": 0.0192, \"mpc\": 0.99,\n"
    "             \"mpd_deg\": 2.1, \"family\": \"same-direction\", \"n\": 1, \"unknown\": true,\n"
    "             \"shape\": [{\"node\": 1, \"re\": 1.0, \"im\": 0.0},\n"
    "                       {\"node\": 101, \"re\": 0.8, \"im\": 0.01}]},\n"
    "           {\"index\": 2, \"frequency_hz\": 179.08, \"damping_ratio\": 0.0213,\n"
    "             \"family\": \"opposite-direction\",\n"
    "             \"shape\": [{\"node\": 101, \"re\": -0.45, \"im\": 0.02},\n"
    "                       {\"node\": 1, \"re\": 1, \"im\": -0.125}]}]}\n";

static void reads_the_documented_example(void **state)
{
    (void)state;
    char path[512];
    ema_mode_set *s;
    ema_error err;
    put(path, sizeof path, "example.json", example);
    assert_int_equal(ema_modes_read(path, &s, &err), EMA_OK);
    assert_string_equal(s->method, "lsce");
    assert_string_equal(s->frf_type, "accelerance");
    assert_string_equal(s->scaling, "");
    assert_close(s->band_hz[0], 20, 0, 0);
    assert_close(s->band_hz[1], 320, 0, 0);
    assert_int_equal(s->n_modes, 2);
    assert_int_equal(s->n_dof, 2);
    assert_int_equal(s->dof_node[0], 1);
    assert_int_equal(s->dof_node[1], 101);
    assert_int_equal(s->dof_dir[0], EMA_DIR_RADIAL);
    assert_int_equal(s->n_points, 2);
    const ema_point *p = ema_mode_set_point(s, 101);
    assert_non_null(p);
    assert_string_equal(p->label, "S01");
    assert_string_equal(p->part, "sidewall");
    assert_close(p->angle_deg, 22.5, 0, 0);
    const ema_mode *m = &s->modes[0];
    assert_int_equal(m->index, 1);
    assert_close(m->frequency_hz, 55.58, 1e-15, 0);
    assert_close(m->damping_ratio, 0.0192, 1e-15, 0);
    assert_close(m->mpc, 0.99, 1e-15, 0);
    assert_close(m->mpd_deg, 2.1, 1e-15, 0);
    assert_string_equal(m->family, "same-direction");
    assert_int_equal(m->n, 1);
    assert_close(creal(m->shape[1]), 0.8, 1e-15, 0);
    assert_close(cimag(m->shape[1]), 0.01, 1e-15, 0);
    m = &s->modes[1];
    assert_true(isnan(m->mpc));
    assert_true(isnan(m->mpd_deg));
    assert_int_equal(m->n, -1);
    assert_string_equal(m->family, "opposite-direction");
    /* Listed in another order: matched by node, not by position. */
    assert_close(creal(m->shape[0]), 1.0, 0, 0);
    assert_close(cimag(m->shape[0]), -0.125, 0, 0);
    assert_close(creal(m->shape[1]), -0.45, 0, 0);
    ema_mode_set_free(s);
    unlink(path);
}

static void round_trip(void **state)
{
    (void)state;
    ema_mode_set *s, *r;
    assert_int_equal(ema_mode_set_alloc(&s, 3, 4, NULL), EMA_OK);
    strcpy(s->method, "plscf");
    strcpy(s->frf_type, "mobility");
    strcpy(s->scaling, "unity-modal-a");
    s->band_hz[0] = 12.5;
    s->band_hz[1] = 287.25;
    int nodes[4] = {3, 3, 17, 205}, dirs[4] = {1, 2, -1, 3};
    ema_point pts[3] = {{3, "T03", "tread", 45.0, 1}, {17, "S17", "sidewall", NAN, -1},
                        {205, "R05", "rim", 337.5, 3}};
    assert_int_equal(ema_mode_set_set_points(s, pts, 3, NULL), EMA_OK);
    uint64_t seed = 0x5eed;
    for (size_t j = 0; j < 4; j++) {
        s->dof_node[j] = nodes[j];
        s->dof_dir[j] = dirs[j];
    }
    for (size_t k = 0; k < 3; k++) {
        ema_mode *m = &s->modes[k];
        m->index = (int)k + 4;
        m->frequency_hz = 61.385 * (double)(k + 1) + ema_test_rand(&seed);
        m->damping_ratio = 0.01 + 0.02 * ema_test_rand(&seed);
        for (size_t j = 0; j < 4; j++)
            m->shape[j] = ema_test_randn(&seed) + I * ema_test_randn(&seed) * 1e-3;
    }
    s->modes[0].mpc = 0.987654321;
    s->modes[0].mpd_deg = 3.25;
    strcpy(s->modes[1].family, "opposite-direction");
    s->modes[1].n = 7;
    s->modes[2].n = 0;
    char path[512];
    snprintf(path, sizeof path, "%s/rt.json", tmpdir);
    ema_error err;
    assert_int_equal(ema_modes_write(path, s, &err), EMA_OK);
    char *text = slurp(path);
    /* NaN mpc/mpd are absent keys, not null or NaN. */
    int n_mpc = 0;
    for (const char *q = text; (q = strstr(q, "\"mpc\"")); q++)
        n_mpc++;
    assert_int_equal(n_mpc, 1);
    assert_null(strstr(text, "NaN"));
    assert_null(strstr(text, "null"));
    free(text);
    assert_int_equal(ema_modes_read(path, &r, &err), EMA_OK);
    assert_string_equal(r->method, "plscf");
    assert_string_equal(r->frf_type, "mobility");
    assert_string_equal(r->scaling, "unity-modal-a");
    assert_close(r->band_hz[0], 12.5, 0, 0);
    assert_close(r->band_hz[1], 287.25, 0, 0);
    assert_int_equal(r->n_modes, 3);
    assert_int_equal(r->n_dof, 4);
    assert_int_equal(r->n_points, 3);
    for (size_t i = 0; i < 3; i++) {
        assert_int_equal(r->points[i].node, pts[i].node);
        assert_string_equal(r->points[i].label, pts[i].label);
        assert_string_equal(r->points[i].part, pts[i].part);
        assert_int_equal(r->points[i].direction, pts[i].direction);
    }
    assert_true(isnan(r->points[1].angle_deg));
    assert_close(r->points[2].angle_deg, 337.5, 0, 0);
    for (size_t j = 0; j < 4; j++) {
        assert_int_equal(r->dof_node[j], nodes[j]);
        assert_int_equal(r->dof_dir[j], dirs[j]);
    }
    for (size_t k = 0; k < 3; k++) {
        const ema_mode *a = &s->modes[k], *b = &r->modes[k];
        assert_int_equal(b->index, a->index);
        assert_close(b->frequency_hz, a->frequency_hz, 1e-14, 0);
        assert_close(b->damping_ratio, a->damping_ratio, 1e-14, 0);
        assert_string_equal(b->family, a->family);
        assert_int_equal(b->n, a->n);
        for (size_t j = 0; j < 4; j++) {
            assert_close(creal(b->shape[j]), creal(a->shape[j]), 1e-14, 1e-300);
            assert_close(cimag(b->shape[j]), cimag(a->shape[j]), 1e-14, 1e-300);
        }
    }
    assert_close(r->modes[0].mpc, 0.987654321, 1e-14, 0);
    assert_close(r->modes[0].mpd_deg, 3.25, 0, 0);
    assert_true(isnan(r->modes[1].mpc));
    assert_true(isnan(r->modes[2].mpd_deg));
    ema_mode_set_free(r);

    /* A value that cannot be written leaves the old file in place and no temporary behind. */
    s->modes[1].frequency_hz = NAN;
    assert_int_equal(ema_modes_write(path, s, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "modes[1].frequency_hz"));
    assert_int_equal(ema_modes_read(path, &r, NULL), EMA_OK);
    ema_mode_set_free(r);
    s->modes[1].frequency_hz = 100;
    s->dof_node[3] = 3;
    s->dof_dir[3] = 2;
    assert_int_equal(ema_modes_write(path, s, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "appears twice"));
    unlink(path);
    char bad[600];
    snprintf(bad, sizeof bad, "%s/no/such/dir/x.json", tmpdir);
    s->dof_node[3] = 205;
    s->dof_dir[3] = 3;
    assert_int_equal(ema_modes_write(bad, s, &err), EMA_EIO);
    assert_non_null(strstr(err.detail, bad));
    ema_mode_set_free(s);
}

/* A file whose reading fails with status and exactly this detail (after "<path>: "). */
static void expect_error(const char *text, ema_status want, const char *detail)
{
    char path[512];
    put(path, sizeof path, "bad.json", text);
    ema_mode_set *s = (ema_mode_set *)&path; /* must be reset to NULL */
    ema_error err;
    ema_status st = ema_modes_read(path, &s, &err);
    if (st != want || strncmp(err.detail, path, strlen(path)) != 0 ||
        strstr(err.detail, detail) == NULL) {
        print_error("file %s\nstatus %d (want %d), detail \"%s\"\nwant it to contain \"%s\"\n",
                    text, (int)st, (int)want, err.detail, detail);
        fail();
    }
    assert_null(s);
    unlink(path);
}

#define HEAD "{\"format\": \"ema-modes-1\", \"method\": \"lsce\", "
#define SH2 "\"shape\": [{\"node\": 1, \"re\": 1, \"im\": 0}, {\"node\": 2, \"re\": 0.5, \"im\": 0}]"
#define M(f) "{\"frequency_hz\": " #f ", \"damping_ratio\": 0.01, " SH2 "}"

static void error_paths(void **state)
{
    (void)state;
    expect_error("{\"format\": \"ema-modes-1\", \"modes\": [", EMA_EFORMAT, ": line ");
    expect_error("[1, 2]", EMA_EFORMAT, "expected a JSON object at the top level");
    expect_error("{\"modes\": []}", EMA_EFORMAT, ": format: missing (expected a string)");
    expect_error("{\"format\": \"ema-modes-2\", \"modes\": [" M(50) "]}", EMA_EFORMAT,
                 ": format: \"ema-modes-2\": expected \"ema-modes-1\"");
    expect_error("{\"format\": 1}", EMA_EFORMAT, ": format: expected a string");
    expect_error(HEAD "\"band_hz\": [1, 2]}", EMA_EFORMAT, ": modes: missing (expected an array)");
    expect_error(HEAD "\"modes\": []}", EMA_EFORMAT, ": modes: expected at least one mode");
    expect_error(HEAD "\"modes\": [" M(50) ", " M(-3) "]}", EMA_EFORMAT,
                 ": modes[1].frequency_hz: expected a number > 0");
    expect_error(HEAD "\"modes\": [" M(50) ", " M(0) "]}", EMA_EFORMAT,
                 ": modes[1].frequency_hz: expected a number > 0");
    expect_error(HEAD "\"modes\": [" M(50) ", " M("60") "]}", EMA_EFORMAT,
                 ": modes[1].frequency_hz: expected a number");
    expect_error(HEAD "\"modes\": [{\"damping_ratio\": 0.01, " SH2 "}]}", EMA_EFORMAT,
                 ": modes[0].frequency_hz: missing (expected a number)");
    expect_error(HEAD "\"modes\": [{\"frequency_hz\": 3, " SH2 "}]}", EMA_EFORMAT,
                 ": modes[0].damping_ratio: missing");
    expect_error(HEAD "\"modes\": [{\"frequency_hz\": 3, \"damping_ratio\": 1.5, " SH2 "}]}",
                 EMA_EFORMAT, ": modes[0].damping_ratio: expected a number in [0, 1)");
    expect_error(HEAD "\"modes\": [" M(50) ", {\"frequency_hz\": 3, \"damping_ratio\": 0}]}",
                 EMA_EFORMAT, ": modes[1].shape: missing (expected an array)");
    expect_error(HEAD "\"modes\": [{\"frequency_hz\": 3, \"damping_ratio\": 0, \"shape\": []}]}",
                 EMA_EFORMAT, ": modes[0].shape: expected at least one entry");
    expect_error(HEAD "\"modes\": [{\"frequency_hz\": 3, \"damping_ratio\": 0, \"shape\": "
                      "[{\"node\": 1, \"im\": 0}]}]}",
                 EMA_EFORMAT, ": modes[0].shape[0].re: missing (expected a number)");
    expect_error(HEAD "\"modes\": [{\"frequency_hz\": 3, \"damping_ratio\": 0, \"shape\": "
                      "[{\"node\": 0, \"re\": 1, \"im\": 0}]}]}",
                 EMA_EFORMAT, ": modes[0].shape[0].node: expected an integer >= 1");
    expect_error(HEAD "\"modes\": [{\"frequency_hz\": 3, \"damping_ratio\": 0, \"shape\": "
                      "[{\"node\": 1.5, \"re\": 1, \"im\": 0}]}]}",
                 EMA_EFORMAT, ": modes[0].shape[0].node: expected an integer");
    /* Duplicate DOF in a shape; the same node in another direction is a different DOF. */
    expect_error(HEAD "\"modes\": [{\"frequency_hz\": 3, \"damping_ratio\": 0, \"shape\": "
                      "[{\"node\": 4, \"re\": 1, \"im\": 0}, {\"node\": 4, \"re\": 2, \"im\": 0,"
                      " \"direction\": \"radial\"}]}]}",
                 EMA_EFORMAT, ": modes[0].shape[1].node: node 4 radial already in shape[0]");
    expect_error(HEAD "\"modes\": [" M(50) ", {\"frequency_hz\": 3, \"damping_ratio\": 0, "
                      "\"shape\": [{\"node\": 2, \"re\": 1, \"im\": 0}, {\"node\": 2, \"re\": 1, "
                      "\"im\": 0}]}]}",
                 EMA_EFORMAT, ": modes[1].shape[1].node: node 2 radial appears twice");
    /* Shapes over different node sets. */
    expect_error(HEAD "\"modes\": [" M(50) ", {\"frequency_hz\": 3, \"damping_ratio\": 0, "
                      "\"shape\": [{\"node\": 1, \"re\": 1, \"im\": 0}, {\"node\": 3, \"re\": 1, "
                      "\"im\": 0}]}]}",
                 EMA_EFORMAT, ": modes[1].shape[1].node: node 3 radial is not a DOF of modes[0]");
    expect_error(HEAD "\"modes\": [" M(50) ", {\"frequency_hz\": 3, \"damping_ratio\": 0, "
                      "\"shape\": [{\"node\": 1, \"re\": 1, \"im\": 0}]}]}",
                 EMA_EFORMAT, ": modes[1].shape: 1 entries, expected 2");
    expect_error(HEAD "\"modes\": [" M(50) ", {\"frequency_hz\": 3, \"damping_ratio\": 0, "
                      "\"shape\": [{\"node\": 1, \"re\": 1, \"im\": 0}, {\"node\": 2, \"re\": 1, "
                      "\"im\": 0, \"direction\": \"tangential\"}]}]}",
                 EMA_EFORMAT, ": modes[1].shape[1].node: node 2 tangential is not a DOF");
    expect_error(HEAD "\"modes\": [{\"frequency_hz\": 3, \"damping_ratio\": 0, \"shape\": "
                      "[{\"node\": 1, \"re\": 1, \"im\": 0, \"direction\": \"sideways\"}]}]}",
                 EMA_EFORMAT, ": modes[0].shape[0].direction: \"sideways\": expected radial");
    expect_error(HEAD "\"modes\": [{\"frequency_hz\": 3, \"damping_ratio\": 0, "
                      "\"family\": \"sideways\", " SH2 "}]}",
                 EMA_EFORMAT, ": modes[0].family: \"sideways\": expected \"same-direction\"");
    expect_error(HEAD "\"modes\": [{\"frequency_hz\": 3, \"damping_ratio\": 0, \"n\": -2, " SH2
                      "}]}",
                 EMA_EFORMAT, ": modes[0].n: expected an integer >= 0");
    expect_error(HEAD "\"modes\": [{\"frequency_hz\": 3, \"damping_ratio\": 0, \"mpc\": 1.2, " SH2
                      "}]}",
                 EMA_EFORMAT, ": modes[0].mpc: expected a number in [0, 1]");
    expect_error(HEAD "\"modes\": [{\"frequency_hz\": 3, \"damping_ratio\": 0, \"index\": 0, " SH2
                      "}]}",
                 EMA_EFORMAT, ": modes[0].index: expected an integer >= 1");
    expect_error(HEAD "\"modes\": [3]}", EMA_EFORMAT, ": modes[0]: expected an object");
    expect_error(HEAD "\"band_hz\": [300, 20], \"modes\": [" M(50) "]}", EMA_EFORMAT,
                 ": band_hz: expected 0 <= lo <= hi");
    expect_error(HEAD "\"band_hz\": 20, \"modes\": [" M(50) "]}", EMA_EFORMAT,
                 ": band_hz: expected an array of two numbers");
    expect_error("{\"format\": \"ema-modes-1\", \"frf_type\": \"inertance\", \"modes\": [" M(50)
                 "]}",
                 EMA_EFORMAT, ": frf_type: \"inertance\": expected \"accelerance\"");
    expect_error("{\"format\": \"ema-modes-1\", \"method\": \"a-method-name-too-long\", "
                 "\"modes\": [" M(50) "]}",
                 EMA_EFORMAT, ": method: expected a string of at most 15 characters");
    expect_error(HEAD "\"points\": [{\"node\": 1}, {\"node\": 1, \"part\": \"rim\"}], \"modes\": "
                      "[" M(50) "]}",
                 EMA_EFORMAT, ": points[1].node: node 1 already in points[0]");
    expect_error(HEAD "\"points\": [{\"label\": \"T01\"}], \"modes\": [" M(50) "]}", EMA_EFORMAT,
                 ": points[0].node: missing (expected an integer)");
    expect_error(HEAD "\"points\": {}, \"modes\": [" M(50) "]}", EMA_EFORMAT,
                 ": points: expected an array");
    expect_error(HEAD "\"modes\": [" M(50) "], \"modes\": [" M(60) "]}", EMA_EFORMAT,
                 "duplicate object key");

    char path[512];
    snprintf(path, sizeof path, "%s/does-not-exist.json", tmpdir);
    ema_mode_set *s;
    ema_error err;
    assert_int_equal(ema_modes_read(path, &s, &err), EMA_EIO);
    assert_non_null(strstr(err.detail, path));
    assert_null(s);
}

/* The optional keys of the route and the screening, and the uncertainty per mode, as the
 * documentation spells them (docs/formats.md), written and read back. */
static void provenance_and_uncertainty(void **state)
{
    (void)state;
    const char *text =
        "{\"format\": \"ema-modes-1\", \"method\": \"plscf\", \"route\": \"wavenumber\",\n"
        " \"ring_points\": 34,\n"
        " \"excluded_frfs\": [{\"response\": 201, \"reference\": 1, \"reason\": \"noise\",\n"
        "                    \"roughness\": 1.02, \"median_coherence\": 0.31},\n"
        "                   {\"response\": 202, \"response_direction\": \"axial\",\n"
        "                    \"reference\": 2, \"reason\": \"zero\"}],\n"
        " \"excluded_dofs\": [{\"node\": 201}, {\"node\": 202, \"direction\": \"axial\"}],\n"
        " \"modes\": [{\"frequency_hz\": 171.94, \"damping_ratio\": 0.0395,\n"
        "             \"frequency_uncertainty_hz\": 0.652, \"damping_uncertainty\": 0.0031,\n"
        "             \"contaminated\": true, " SH2 "},\n"
        "           {\"frequency_hz\": 188.5, \"damping_ratio\": 0.0234,\n"
        "             \"frequency_uncertainty_hz\": 0.0125, \"contaminated\": false, " SH2 "},\n"
        "           {\"frequency_hz\": 190.5, \"damping_ratio\": 0.0236, " SH2 "}]}\n";
    char path[512], out[512];
    put(path, sizeof path, "prov.json", text);
    ema_mode_set *s, *r;
    ema_error err;
    assert_int_equal(ema_modes_read(path, &s, &err), EMA_OK);
    assert_string_equal(s->route, "wavenumber");
    assert_int_equal(s->ring_points, 34);
    assert_int_equal(s->n_excluded_frfs, 2);
    assert_int_equal(s->excluded_frfs[0].resp_node, 201);
    assert_int_equal(s->excluded_frfs[0].ref_node, 1);
    assert_int_equal(s->excluded_frfs[0].resp_dir, EMA_DIR_RADIAL);
    assert_string_equal(s->excluded_frfs[0].reason, "noise");
    assert_close(s->excluded_frfs[0].roughness, 1.02, 1e-15, 0);
    assert_close(s->excluded_frfs[0].median_coherence, 0.31, 1e-15, 0);
    assert_int_equal(s->excluded_frfs[1].resp_dir, EMA_DIR_AXIAL);
    assert_string_equal(s->excluded_frfs[1].reason, "zero");
    assert_true(isnan(s->excluded_frfs[1].roughness));
    assert_true(isnan(s->excluded_frfs[1].median_coherence));
    assert_int_equal(s->n_excluded_dofs, 2);
    assert_int_equal(s->excluded_dof_node[1], 202);
    assert_int_equal(s->excluded_dof_dir[1], EMA_DIR_AXIAL);
    assert_close(s->modes[0].frequency_uncertainty_hz, 0.652, 1e-15, 0);
    assert_close(s->modes[0].damping_uncertainty, 0.0031, 1e-15, 0);
    assert_int_equal(s->modes[0].contaminated, 1);
    assert_int_equal(s->modes[1].contaminated, 0);
    assert_true(isnan(s->modes[1].damping_uncertainty));
    assert_int_equal(s->modes[2].contaminated, -1);
    assert_true(isnan(s->modes[2].frequency_uncertainty_hz));
    /* written as read */
    snprintf(out, sizeof out, "%s/prov-out.json", tmpdir);
    assert_int_equal(ema_modes_write(out, s, &err), EMA_OK);
    assert_int_equal(ema_modes_read(out, &r, &err), EMA_OK);
    assert_string_equal(r->route, "wavenumber");
    assert_int_equal(r->ring_points, 34);
    assert_int_equal(r->n_excluded_frfs, 2);
    assert_int_equal(r->excluded_frfs[1].resp_dir, EMA_DIR_AXIAL);
    assert_int_equal(r->excluded_frfs[1].ref_node, 2);
    assert_string_equal(r->excluded_frfs[1].reason, "zero");
    assert_close(r->excluded_frfs[0].median_coherence, 0.31, 1e-15, 0);
    assert_int_equal(r->n_excluded_dofs, 2);
    assert_int_equal(r->excluded_dof_node[0], 201);
    for (size_t k = 0; k < 3; k++) {
        assert_int_equal(r->modes[k].contaminated, s->modes[k].contaminated);
        assert_true(isnan(r->modes[k].frequency_uncertainty_hz) ==
                    isnan(s->modes[k].frequency_uncertainty_hz));
    }
    assert_close(r->modes[0].frequency_uncertainty_hz, 0.652, 1e-14, 0);
    assert_close(r->modes[0].damping_uncertainty, 0.0031, 1e-14, 0);
    assert_true(isnan(r->modes[1].damping_uncertainty));
    char *w = slurp(out);
    /* the keys readers look for, spelled as documented; absent values are absent keys */
    assert_non_null(strstr(w, "\"frequency_uncertainty_hz\""));
    assert_non_null(strstr(w, "\"excluded_dofs\""));
    assert_null(strstr(w, "NaN"));
    assert_null(strstr(w, "null"));
    free(w);
    /* a copy carries them too */
    ema_mode_set *c;
    assert_int_equal(ema_mode_set_alloc(&c, 1, 2, NULL), EMA_OK);
    assert_int_equal(ema_mode_set_copy_provenance(c, r, &err), EMA_OK);
    assert_string_equal(c->route, "wavenumber");
    assert_int_equal(c->n_excluded_frfs, 2);
    assert_int_equal(c->excluded_dof_dir[1], EMA_DIR_AXIAL);
    ema_mode_set_free(c);
    ema_mode_set_free(r);
    /* what the reader would refuse is not written */
    s->modes[1].frequency_uncertainty_hz = -1;
    assert_int_equal(ema_modes_write(out, s, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "modes[1].frequency_uncertainty_hz"));
    s->modes[1].frequency_uncertainty_hz = 0.01;
    s->excluded_frfs[0].median_coherence = 1.5;
    assert_int_equal(ema_modes_write(out, s, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "excluded_frfs[0].median_coherence"));
    ema_mode_set_free(s);
    unlink(path);
    unlink(out);
    expect_error(HEAD "\"modes\": [{\"frequency_hz\": 3, \"damping_ratio\": 0, "
                      "\"frequency_uncertainty_hz\": -0.1, " SH2 "}]}",
                 EMA_EFORMAT, ": modes[0].frequency_uncertainty_hz: expected a number >= 0");
    expect_error(HEAD "\"modes\": [{\"frequency_hz\": 3, \"damping_ratio\": 0, "
                      "\"contaminated\": 1, " SH2 "}]}",
                 EMA_EFORMAT, ": modes[0].contaminated: expected true or false");
    expect_error(HEAD "\"excluded_frfs\": [{\"response\": 0, \"reference\": 1}], \"modes\": "
                      "[" M(50) "]}",
                 EMA_EFORMAT, ": excluded_frfs[0].response: expected an integer >= 1");
    expect_error(HEAD "\"excluded_frfs\": [{\"response\": 3}], \"modes\": [" M(50) "]}",
                 EMA_EFORMAT, ": excluded_frfs[0].reference: missing");
    expect_error(HEAD "\"excluded_frfs\": [{\"response\": 3, \"reference\": 1, "
                      "\"median_coherence\": 2}], \"modes\": [" M(50) "]}",
                 EMA_EFORMAT, ": excluded_frfs[0].median_coherence: expected a number in [0, 1]");
    expect_error(HEAD "\"excluded_dofs\": [{\"node\": 5, \"direction\": \"up\"}], \"modes\": "
                      "[" M(50) "]}",
                 EMA_EFORMAT, ": excluded_dofs[0].direction: \"up\": expected radial");
    expect_error(HEAD "\"ring_points\": -4, \"modes\": [" M(50) "]}", EMA_EFORMAT,
                 ": ring_points: expected an integer >= 0");
    expect_error(HEAD "\"route\": \"a-route-name-too-long\", \"modes\": [" M(50) "]}",
                 EMA_EFORMAT, ": route: expected a string of at most 15 characters");
}

static void input_is_not_modified(void **state)
{
    (void)state;
    char path[512];
    put(path, sizeof path, "in.json", example);
    ema_mode_set *s;
    assert_int_equal(ema_modes_read(path, &s, NULL), EMA_OK);
    ema_mode_set_free(s);
    char *text = slurp(path);
    assert_string_equal(text, example);
    free(text);
    unlink(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(reads_the_documented_example),
        cmocka_unit_test(round_trip),
        cmocka_unit_test(error_paths),
        cmocka_unit_test(provenance_and_uncertainty),
        cmocka_unit_test(input_is_not_modified),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
