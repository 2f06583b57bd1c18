/* LSCE at its defaults (`ema modes --method lsce` without the wavenumber split) on virtual
 * rim-fixed hammer tests of the continuous tire made by the independent generator
 * (tests/gen/ringgen.c; its truth.csv holds every mode of every wavenumber): 34 tread points x
 * tread and sidewall responses, 2-4 % damping, no exponential window, several seeds and
 * signal-to-noise ratios from 30 to 60 dB, the FRFs written directly and estimated by `ema frf`
 * from the generator's recordings, and model variants (shear-coupled sidewall, tread response
 * only, heavier damping, 24 points). A line of the truth is separated when its half-power band
 * f (1 +- zeta) overlaps that of no other line (tests/ring_truth.h); it is found when a mode lies
 * within 0.2 % in frequency and 10 % in damping. Heavier than the unit tests: suite `chain`. */
#include <unistd.h>
#include "ema_test.h"
#include "ring_truth.h"
#include "ema.h"

typedef struct tally {
    size_t runs, found, lines, spurious, worst_spurious;
} tally;

/* Generate with "gen_args" into a fresh directory (campaign: also `ema frf` on it), identify,
 * score, add to *t. Skips the test when the generator or the tool is not available. */
static void run_case(const char *gen_args, int campaign, tally *t)
{
    char dir[256], args[1024], path[600], msg[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(args, sizeof args, "%s -o '%s' --no-rim %s", campaign ? "campaign" : "frf", dir,
             gen_args);
    if (ring_generate(args)) {
        ring_remove_dir(dir);
        print_message("# EMA_RINGGEN not set or failed: skipped\n");
        skip();
    }
    snprintf(path, sizeof path, "%s/frf.uff", dir);
    if (campaign) {
        const char *ema = getenv("EMA_BIN");
        if (!ema) {
            ring_remove_dir(dir);
            print_message("# EMA_BIN not set: skipped\n");
            skip();
        }
        char cmd[2048];
        snprintf(path, sizeof path, "%s/frf-ema.uff", dir);
        snprintf(cmd, sizeof cmd, "'%s' frf '%s/campaign.json' -o '%s' -q", ema, dir, path);
        assert_int_equal(system(cmd), 0);
    }
    ring_truth *tr = malloc(sizeof *tr);
    assert_non_null(tr);
    assert_int_equal(ring_truth_read(dir, tr), 0);
    ema_mode_set *ms = NULL;
    if (ring_lsce_modes(path, &ms, msg, sizeof msg))
        print_error("%s: %s\n", path, msg);
    assert_non_null(ms);
    ring_score sc = ring_score_modes(tr, ms, 40, 300, 0.002, 0.10);
    print_message("# %s %s: %zu of %zu separated lines (worst %.3f %%, %.1f %%), %zu modes in "
                  "40-300 Hz, %zu noise, %zu more than 0.5 %% from a line\n",
                  campaign ? "campaign + ema frf" : "frf", gen_args, sc.found, sc.lines,
                  100 * sc.worst_f, 100 * sc.worst_d, sc.in_band, sc.spurious, sc.off_line);
    /* every run: at least 70 % of its separated lines, at most two noise modes */
    assert_true(sc.lines >= 5);
    assert_true(10 * sc.found >= 7 * sc.lines);
    assert_true(sc.spurious <= 2);
    t->runs++;
    t->found += sc.found;
    t->lines += sc.lines;
    t->spurious += sc.spurious;
    if (sc.spurious > t->worst_spurious)
        t->worst_spurious = sc.spurious;
    ema_mode_set_free(ms);
    free(tr);
    ring_remove_dir(dir);
}

static void report(const char *what, const tally *t)
{
    print_message("# %s: %zu runs, %zu of %zu separated lines (%.1f %%), %zu noise modes (at most "
                  "%zu in a run)\n",
                  what, t->runs, t->found, t->lines, 100.0 * (double)t->found / (double)t->lines,
                  t->spurious, t->worst_spurious);
}

/* Five seeds at 30, 35, 45 and 60 dB. Measured: 200 of 200 lines, worst 0.025 % and 3.9 % (at
 * 30 dB), no noise mode. Asserted over the seeds: at least 95 %. */
static void seeds_and_noise_levels(void **state)
{
    (void)state;
    tally t = {0};
    const double snr[] = {30, 35, 45, 60};
    for (int c = 0; c < 4; c++)
        for (int seed = 1; seed <= 5; seed++) {
            char a[128];
            snprintf(a, sizeof a, "--seed %d --snr-db %g", seed, snr[c]);
            run_case(a, 0, &t);
        }
    report("seeds 1-5 x 30, 35, 45, 60 dB", &t);
    assert_true(100 * t.found >= 95 * t.lines);
}

/* The same model through recordings: `ema frf` (no processing block; band 20-320 Hz, 0.4 Hz
 * lines). Measured: 10 of 10 lines in every run. */
static void campaign_through_ema_frf(void **state)
{
    (void)state;
    tally t = {0};
    const double snr[] = {30, 45};
    for (int c = 0; c < 2; c++)
        for (int seed = 1; seed <= 2; seed++) {
            char a[128];
            snprintf(a, sizeof a, "--seed %d --snr-db %g --band 20:320", seed, snr[c]);
            run_case(a, 1, &t);
        }
    report("campaigns", &t);
    assert_int_equal(t.found, t.lines);
}

/* Other models: sidewall with shear coupling (m_s/m_t = 0.66), the tread response only, damping
 * 3-4 % in both families, 24 points. Measured: every separated line in every run. */
static void model_variants(void **state)
{
    (void)state;
    tally t = {0};
    static const char *const var[] = {"--gs 4e4 --ms 13.3", "--no-sidewall",
                                      "--zeta-same 0.03:0.04 --zeta-opp 0.03:0.04",
                                      "--points 24"};
    for (int v = 0; v < 4; v++)
        for (int c = 0; c < 2; c++) {
            char a[256];
            snprintf(a, sizeof a, "--seed %d --snr-db %d %s", 1 + c, c ? 45 : 30, var[v]);
            run_case(a, 0, &t);
        }
    report("model variants", &t);
    assert_true(100 * t.found >= 95 * t.lines);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(seeds_and_noise_levels),
        cmocka_unit_test(campaign_through_ema_frf),
        cmocka_unit_test(model_variants),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
