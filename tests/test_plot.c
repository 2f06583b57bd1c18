/* Plots: the files exist, are SVG or PNG of the asked size (read back from the PNG header), and a
 * failed plot leaves nothing behind. */
#include <complex.h>
#include <dirent.h>
#include <math.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "ema_test.h"
#include "ema.h"
#include "ema/plot.h"

static char tmpdir[256];

static int setup(void **state)
{
    (void)state;
    return ema_test_tmpdir(tmpdir, sizeof tmpdir) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    if (!getenv("EMA_TEST_KEEP"))
        rmdir(tmpdir);
    return 0;
}

static unsigned char *slurp(const char *path, size_t *len)
{
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return NULL;
    fseek(fp, 0, SEEK_END);
    long n = ftell(fp);
    rewind(fp);
    unsigned char *s = calloc((size_t)n + 1, 1);
    assert_non_null(s);
    assert_int_equal(fread(s, 1, (size_t)n, fp), (size_t)n);
    fclose(fp);
    *len = (size_t)n;
    return s;
}

static void done_with(const char *path)
{
    if (!getenv("EMA_TEST_KEEP"))
        unlink(path);
}

static unsigned long be32(const unsigned char *p)
{
    return ((unsigned long)p[0] << 24) | ((unsigned long)p[1] << 16) |
           ((unsigned long)p[2] << 8) | p[3];
}

/* A PNG file: signature, then the IHDR chunk with the width and height. */
static void assert_png(const char *path, unsigned long w, unsigned long h)
{
    size_t n;
    unsigned char *s = slurp(path, &n);
    assert_non_null(s);
    static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    assert_true(n > 33 + 12);
    assert_memory_equal(s, sig, 8);
    assert_int_equal(be32(s + 8), 13);
    assert_memory_equal(s + 12, "IHDR", 4);
    assert_int_equal(be32(s + 16), w);
    assert_int_equal(be32(s + 20), h);
    /* Ends with the IEND chunk: the file is complete. */
    assert_memory_equal(s + n - 8, "IEND", 4);
    free(s);
}

static void assert_svg(const char *path)
{
    size_t n;
    unsigned char *s = slurp(path, &n);
    assert_non_null(s);
    assert_true(n > 200);
    assert_memory_equal(s, "<?xml", 5);
    assert_non_null(strstr((char *)s, "<svg"));
    assert_non_null(strstr((char *)s, "</svg>"));
    free(s);
}

/* The report's kind of page: a log-magnitude FRF over phase and coherence, with a right axis. */
static void frf_panels(const char *path, int w, int h)
{
    enum { N = 400 };
    static double f[N], mag[N], ph[N], coh[N], order[6], fo[6];
    for (int i = 0; i < N; i++) {
        f[i] = 5 + 0.75 * i;
        double complex s = 2 * M_PI * f[i] * I;
        double complex hh = 0;
        const double fr[3] = {55.58, 131.59, 209.13};
        for (int r = 0; r < 3; r++) {
            double wr = 2 * M_PI * fr[r];
            hh += s * s / (wr * wr + 2 * 0.02 * wr * s + s * s);
        }
        mag[i] = cabs(hh);
        ph[i] = carg(hh) * 180 / M_PI;
        coh[i] = 0.97 - 0.3 * exp(-pow((f[i] - 90) / 5, 2));
    }
    for (int k = 0; k < 6; k++) {
        fo[k] = 55.6 + 0.1 * k;
        order[k] = 10 + 2 * k;
    }
    ema_plot_series s1[] = {
        {.x = fo, .y = order, .n = 6, .label = "stable", .style = EMA_PLOT_MARKERS, .color = 1,
         .marker = EMA_PLOT_MARKER_CIRCLE},
        {.x = f, .y = mag, .n = N, .label = "MIF", .style = EMA_PLOT_LINE, .color = 0,
         .right_axis = 1},
    };
    ema_plot_series s2[] = {{.x = f, .y = ph, .n = N, .style = EMA_PLOT_LINE, .color = 2}};
    ema_plot_series s3[] = {{.x = f, .y = coh, .n = N, .style = EMA_PLOT_LINE, .color = 3,
                             .dashed = 1, .label = "coherence"}};
    ema_plot_panel p[3] = {
        {.title = "Stabilization diagram", .ylabel = "Model order", .y2label = "|H| (m/s^2/N)",
         .y2log = 1, .series = s1, .n_series = 2, .height = 2, .xmin = 0, .xmax = 305},
        {.ylabel = "Phase (deg)", .series = s2, .n_series = 1, .ymin = -180, .ymax = 180,
         .xmin = 0, .xmax = 305},
        {.xlabel = "Frequency (Hz)", .ylabel = "Coherence", .series = s3, .n_series = 1,
         .ymin = 0, .ymax = 1.05, .xmin = 0, .xmax = 305},
    };
    ema_error err;
    if (ema_plot_panels(path, p, 3, w, h, &err) != EMA_OK) {
        print_error("%s\n", err.detail);
        fail();
    }
}

static void panels_svg_and_png(void **state)
{
    (void)state;
    char path[512];
    snprintf(path, sizeof path, "%s/frf.svg", tmpdir);
    frf_panels(path, 900, 700);
    assert_svg(path);
    done_with(path);
    snprintf(path, sizeof path, "%s/frf.PNG", tmpdir);
    frf_panels(path, 1037, 611);
    assert_png(path, 1037, 611);
    done_with(path);
}

/* Mode shapes as a deformed ring over the undeformed one, with equal aspect; frequency vs n. */
static void ring_and_scatter(void **state)
{
    (void)state;
    enum { N = 181 };
    static double x0[N], y0[N], x1[N], y1[N];
    for (int i = 0; i < N; i++) {
        double t = 2 * M_PI * i / (N - 1), r = 1 + 0.15 * cos(4 * t);
        x0[i] = cos(t);
        y0[i] = sin(t);
        x1[i] = r * cos(t);
        y1[i] = r * sin(t);
    }
    double n_same[4] = {1, 2, 3, 4}, f_same[4] = {55.6, 66.0, 81.0, 97.0};
    double n_opp[4] = {1, 2, 3, 4}, f_opp[4] = {179.1, 184.7, 188.1, 192.9};
    ema_plot_series ring[] = {
        {.x = x0, .y = y0, .n = N, .style = EMA_PLOT_LINE, .color = 7, .dashed = 1},
        {.x = x1, .y = y1, .n = N, .style = EMA_PLOT_LINE, .color = 1, .label = "n = 4"},
    };
    ema_plot_series sc[] = {
        {.x = n_same, .y = f_same, .n = 4, .style = EMA_PLOT_LINE_MARKERS, .color = 1,
         .marker = EMA_PLOT_MARKER_SQUARE, .label = "same-direction"},
        {.x = n_opp, .y = f_opp, .n = 4, .style = EMA_PLOT_MARKERS, .color = 2,
         .marker = EMA_PLOT_MARKER_TRIANGLE, .label = "opposite-direction"},
    };
    ema_plot_panel p[2] = {
        {.title = "Mode 4: 97.0 Hz", .xlabel = "x (m)", .ylabel = "y (m)", .equal_aspect = 1,
         .series = ring, .n_series = 2, .height = 1.5, .xmin = NAN},
        {.xlabel = "Wavenumber n", .ylabel = "Frequency (Hz)", .series = sc, .n_series = 2},
    };
    char path[512];
    snprintf(path, sizeof path, "%s/ring.png", tmpdir);
    assert_int_equal(ema_plot_panels(path, p, 2, 600, 900, NULL), EMA_OK);
    assert_png(path, 600, 900);
    done_with(path);
}

static void heatmap_files(void **state)
{
    (void)state;
    enum { R = 5, C = 4 };
    double v[R * C];
    for (int j = 0; j < C; j++)
        for (int i = 0; i < R; i++)
            v[i + j * R] = i == j ? 1.0 : 0.1 / (1 + abs(i - j));
    v[4 + 3 * R] = NAN;
    const char *rl[R] = {"55.6 Hz", "66.0 Hz", "81.0 Hz", "97.0 Hz", "114.0 Hz"};
    const char *cl[C] = {"56.1", "65.2", "80.3", "99.9"};
    char path[512];
    ema_error err;
    snprintf(path, sizeof path, "%s/mac.png", tmpdir);
    assert_int_equal(ema_plot_heatmap(path, "MAC", v, R, C, rl, cl, "Model mode (Hz)",
                                      "Measured mode", 1, 640, 560, &err),
                     EMA_OK);
    assert_png(path, 640, 560);
    done_with(path);
    snprintf(path, sizeof path, "%s/mac.svg", tmpdir);
    assert_int_equal(ema_plot_heatmap(path, NULL, v, R, C, NULL, NULL, NULL, NULL, 0, 0, 0, &err),
                     EMA_OK);
    assert_svg(path);
    done_with(path);
    /* Values outside [0, 1] use their own range. */
    v[0] = -3;
    snprintf(path, sizeof path, "%s/signed.png", tmpdir);
    assert_int_equal(ema_plot_heatmap(path, "signed", v, R, C, NULL, NULL, NULL, NULL, 1, 300, 300,
                                      &err),
                     EMA_OK);
    assert_png(path, 300, 300);
    done_with(path);
}

static size_t dir_entries(const char *dir)
{
    DIR *d = opendir(dir);
    assert_non_null(d);
    size_t n = 0;
    struct dirent *e;
    while ((e = readdir(d)))
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, ".."))
            n++;
    closedir(d);
    return n;
}

static void errors_leave_nothing(void **state)
{
    (void)state;
    double x[2] = {0, 1}, y[2] = {1, 2};
    ema_plot_series s = {.x = x, .y = y, .n = 2};
    ema_plot_panel p = {.series = &s, .n_series = 1};
    char path[600];
    ema_error err;
    size_t before = dir_entries(tmpdir);

    snprintf(path, sizeof path, "%s/no/such/dir/a.png", tmpdir);
    assert_int_equal(ema_plot_panels(path, &p, 1, 400, 300, &err), EMA_EIO);
    assert_non_null(strstr(err.detail, path));
    double v[1] = {0.5};
    assert_int_equal(ema_plot_heatmap(path, NULL, v, 1, 1, NULL, NULL, NULL, NULL, 1, 0, 0, &err),
                     EMA_EIO);

    /* The target is a directory: the rename fails, the temporary file is removed. */
    char taken[600];
    snprintf(taken, sizeof taken, "%s/taken.svg", tmpdir);
    assert_int_equal(mkdir(taken, 0700), 0);
    assert_int_equal(ema_plot_panels(taken, &p, 1, 400, 300, &err), EMA_EIO);
    assert_int_equal(dir_entries(tmpdir), before + 1);
    rmdir(taken);

    snprintf(path, sizeof path, "%s/a.pdf", tmpdir);
    assert_int_equal(ema_plot_panels(path, &p, 1, 400, 300, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, ".svg or .png"));
    snprintf(path, sizeof path, "%s/a.png", tmpdir);
    assert_int_equal(ema_plot_panels(path, &p, 1, 100, 300, &err), EMA_EINVAL);
    assert_int_equal(ema_plot_panels(path, &p, 0, 400, 300, &err), EMA_EINVAL);
    assert_int_equal(ema_plot_panels(path, NULL, 1, 400, 300, &err), EMA_EINVAL);
    s.x = NULL;
    assert_int_equal(ema_plot_panels(path, &p, 1, 400, 300, &err), EMA_EINVAL);
    assert_int_equal(ema_plot_heatmap(path, NULL, v, 0, 1, NULL, NULL, NULL, NULL, 1, 0, 0, &err),
                     EMA_EINVAL);
    assert_int_equal(dir_entries(tmpdir), before);
}

/* Data that PLplot cannot draw as such (all NaN, constant values, log axis over values <= 0)
 * still give a valid plot. */
static void degenerate_data(void **state)
{
    (void)state;
    double x[3] = {1, 2, 3}, c[3] = {5, 5, 5}, nan3[3] = {NAN, NAN, NAN}, neg[3] = {-1, 0, -2};
    ema_plot_series s[3] = {{.x = x, .y = c, .n = 3},
                            {.x = x, .y = nan3, .n = 3, .style = EMA_PLOT_MARKERS},
                            {.x = x, .y = neg, .n = 3, .right_axis = 1}};
    ema_plot_panel p = {.series = s, .n_series = 3, .y2log = 1, .y2label = "log"};
    char path[512];
    snprintf(path, sizeof path, "%s/degenerate.png", tmpdir);
    ema_error err;
    assert_int_equal(ema_plot_panels(path, &p, 1, 400, 300, &err), EMA_OK);
    assert_png(path, 400, 300);
    done_with(path);
}

/* The right axis of a stabilization diagram: the summed |H| over the band shown sits in the lower
 * 55 % of the axis (under the legend, clear of the dense markers of the highest orders), with
 * its whole range visible; values outside the band do not stretch the axis. The sum of |H| of a
 * virtual tire test spans 0.12..19 over 20-320 Hz; before, the axis ran to 1.06 times the
 * largest value in log scale, so the curve ran along the top where the legend and the markers
 * of the highest orders hide it. */
static void log_limits_of_a_curve(void **state)
{
    (void)state;
    enum { N = 601 };
    double x[N], y[N], lo, hi;
    for (int i = 0; i < N; i++) {
        x[i] = 20 + 0.5 * i;
        y[i] = 0.12 * pow(19 / 0.12, sin(M_PI * i / (2.0 * (N - 1))));
    }
    y[0] = 500; /* outside the band shown */
    ema_plot_log_limits(x, y, N, 20.25, 320, 0.55, 4, &lo, &hi);
    double a = log10(lo), b = log10(hi);
    assert_true(lo <= 0.12 && lo > 0.09); /* a 4 % margin below the smallest */
    assert_close((log10(19.0) - a) / (b - a), 0.55, 0.01, 0);
    /* at most max_decades below the largest value */
    ema_plot_log_limits(x, y, N, 20.25, 320, 1, 1, &lo, &hi);
    assert_true(lo >= 1.9 * 0.9 && lo < 1.9);
    assert_close(log10(hi), log10(19.0), 0, 1e-9);
    /* no positive value: automatic limits */
    for (int i = 0; i < N; i++)
        y[i] = -1;
    ema_plot_log_limits(x, y, N, NAN, NAN, 0.7, 4, &lo, &hi);
    assert_true(isnan(lo) && isnan(hi));
}

int main(void)
{
    if (!ema_plot_available()) {
        printf("1..0 # SKIP built without PLplot\n");
        return 0;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(panels_svg_and_png),
        cmocka_unit_test(ring_and_scatter),
        cmocka_unit_test(heatmap_files),
        cmocka_unit_test(errors_leave_nothing),
        cmocka_unit_test(degenerate_data),
        cmocka_unit_test(log_limits_of_a_curve),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
