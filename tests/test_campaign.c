/* The ema-campaign-1 reader: the documented example, defaults, derived values and every error. */
#include <string.h>

#include "ema_test.h"
#include "ema/campaign.h"

static char dir[256];

static const char *write_file(const char *name, const char *text)
{
    static char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *fp = fopen(path, "w");
    assert_non_null(fp);
    fputs(text, fp);
    fclose(fp);
    return path;
}

#define EXAMPLE_HEAD                                                                               \
    "{\"format\": \"ema-campaign-1\", \"name\": \"GL073A rim-fixed hammer test\", "               \
    "\"frf_type\": \"accelerance\",\n"                                                             \
    " \"points\": [{\"node\": 1, \"label\": \"T01\", \"part\": \"tread\", \"angle_deg\": 0.0, "    \
    "\"direction\": \"radial\"},\n"                                                                \
    "            {\"node\": 101, \"label\": \"D\", \"part\": \"sidewall\", \"angle_deg\": 0.0, "   \
    "\"direction\": \"radial\"}],\n"

static const char *example =
    EXAMPLE_HEAD
    " \"channels\": [{\"channel\": 1, \"quantity\": \"force\", \"unit\": \"N\", \"scale\": 1.0},\n"
    "              {\"channel\": 2, \"quantity\": \"acceleration\", \"unit\": \"m/s^2\", "
    "\"node\": 1, \"scale\": 1.0}],\n"
    " \"recordings\": [{\"file\": \"hits/T01.wav\", \"excitation_node\": 1}],\n"
    " \"processing\": {\"band_hz\": [20, 320]}}\n";

static void documented_example(void **state)
{
    (void)state;
    const char *path = write_file("example.json", example);
    ema_campaign *c = NULL;
    ema_error err;
    assert_int_equal(ema_campaign_read(path, &c, &err), EMA_OK);
    assert_string_equal(c->name, "GL073A rim-fixed hammer test");
    assert_int_equal(c->frf_type, EMA_FRF_ACCELERANCE);
    assert_int_equal(c->n_points, 2);
    assert_int_equal(c->points[1].node, 101);
    assert_string_equal(c->points[1].part, "sidewall");
    assert_int_equal(c->points[1].direction, EMA_DIR_RADIAL);
    assert_int_equal(c->n_channels, 2);
    assert_int_equal(c->force_index, 0);
    assert_int_equal(c->channels[1].node, 1);
    assert_int_equal(c->channels[1].quantity, EMA_QTY_ACCELERATION);
    assert_int_equal(c->n_recordings, 1);
    char want[600];
    snprintf(want, sizeof want, "%s/hits/T01.wav", dir); /* relative to the campaign file */
    assert_string_equal(c->recordings[0].file, want);
    assert_close(c->processing.band_lo_hz, 20, 0, 0);
    assert_close(c->processing.band_hi_hz, 320, 0, 0);
    /* documented defaults */
    assert_int_equal(c->processing.estimator, EMA_H1);
    assert_close(c->processing.trigger_level, 0.1, 0, 0);
    /* 0: chosen from the data by the run (none when the responses decay within the block) */
    assert_close(c->processing.exp_window_end, 0.0, 0, 0);
    assert_close(c->processing.block_s, 0.0, 0, 0);
    assert_close(c->processing.pulse_drop_db, 20.0, 0, 0);
    ema_campaign_free(c);
}

static void sensitivity_and_units(void **state)
{
    (void)state;
    const char *path = write_file(
        "sens.json", EXAMPLE_HEAD
        " \"channels\": [{\"channel\": 1, \"quantity\": \"force\", \"unit\": \"N\", "
        "\"sensitivity_mv_per_unit\": 2.25, \"full_scale_v\": 10},\n"
        "  {\"channel\": 2, \"quantity\": \"acceleration\", \"unit\": \"g\", \"node\": 101, "
        "\"sensitivity_mv_per_unit\": 100, \"full_scale_v\": 5}],\n"
        " \"recordings\": [{\"file\": \"/abs/T01.flac\", \"excitation_node\": 1}],\n"
        " \"processing\": {\"estimator\": \"Hv\", \"exp_window_end\": 0.05, \"block_s\": 2}}\n");
    ema_campaign *c = NULL;
    assert_int_equal(ema_campaign_read(path, &c, NULL), EMA_OK);
    /* full scale 10 V at 2.25 mV/N is 4444.4 N; 5 V at 100 mV/g is 50 g */
    assert_close(c->channels[0].scale, 10000.0 / 2.25, 1e-12, 0);
    assert_close(c->channels[1].scale, 50.0, 1e-12, 0);
    assert_close(c->channels[1].unit_factor, 9.80665, 1e-12, 0);
    assert_string_equal(c->recordings[0].file, "/abs/T01.flac");
    assert_int_equal(c->processing.estimator, EMA_HV);
    assert_close(c->processing.exp_window_end, 0.05, 0, 0);
    assert_close(c->processing.block_s, 2.0, 0, 0);
    ema_campaign_free(c);
}

typedef struct {
    const char *text;   /* whole file */
    const char *detail; /* fragment of the expected detail */
} bad_case;

#define CH_OK                                                                                      \
    " \"channels\": [{\"channel\": 1, \"quantity\": \"force\", \"unit\": \"N\", \"scale\": 1},"    \
    " {\"channel\": 2, \"quantity\": \"acceleration\", \"unit\": \"m/s^2\", \"node\": 1, "         \
    "\"scale\": 1}],\n"
#define REC_OK " \"recordings\": [{\"file\": \"a.wav\", \"excitation_node\": 1}]"

static void every_error_names_the_place(void **state)
{
    (void)state;
    const bad_case cases[] = {
        {"{\"format\": \"ema-campaign-1\",", "line 1"},
        {"[1, 2]", "JSON object"},
        {"{\"format\": \"ema-campaign-2\"}", "format: \"ema-campaign-2\": expected"},
        {"{\"points\": []}", "format: missing"},
        {EXAMPLE_HEAD REC_OK "}", "channels: missing"},
        {EXAMPLE_HEAD CH_OK "\"processing\": {}}", "recordings: missing"},
        {EXAMPLE_HEAD CH_OK " \"recordings\": [{\"file\": \"a.wav\", \"excitation_node\": 7}]}",
         "recordings[0].excitation_node: 7 is not among the points"},
        {EXAMPLE_HEAD " \"channels\": [{\"channel\": 1, \"quantity\": \"force\", \"unit\": \"N\", "
                      "\"scale\": 1}, {\"channel\": 2, \"quantity\": \"acceleration\", \"unit\": "
                      "\"m/s^2\", \"node\": 55, \"scale\": 1}],\n" REC_OK "}",
         "channels[1].node: 55 is not among the points"},
        {EXAMPLE_HEAD " \"channels\": [{\"channel\": 1, \"quantity\": \"force\", \"unit\": \"N\", "
                      "\"scale\": 1}, {\"channel\": 2, \"quantity\": \"jerk\", \"unit\": "
                      "\"m/s^3\", \"node\": 1, \"scale\": 1}],\n" REC_OK "}",
         "channels[1].quantity: \"jerk\""},
        {EXAMPLE_HEAD " \"channels\": [{\"channel\": 1, \"quantity\": \"force\", \"unit\": \"N\", "
                      "\"scale\": 1}, {\"channel\": 2, \"quantity\": \"acceleration\", \"unit\": "
                      "\"m/s^2\", \"node\": 1, \"scale\": \"big\"}],\n" REC_OK "}",
         "channels[1].scale: expected a number"},
        {EXAMPLE_HEAD " \"channels\": [{\"channel\": 1, \"quantity\": \"force\", \"unit\": \"N\", "
                      "\"scale\": -1}, {\"channel\": 2, \"quantity\": \"acceleration\", \"unit\": "
                      "\"m/s^2\", \"node\": 1, \"scale\": 1}],\n" REC_OK "}",
         "channels[0].scale: -1: expected > 0"},
        {EXAMPLE_HEAD " \"channels\": [{\"channel\": 1, \"quantity\": \"force\", \"unit\": \"kg\", "
                      "\"scale\": 1}, {\"channel\": 2, \"quantity\": \"acceleration\", \"unit\": "
                      "\"m/s^2\", \"node\": 1, \"scale\": 1}],\n" REC_OK "}",
         "channels[0].unit: \"kg\": not a unit of force"},
        {EXAMPLE_HEAD " \"channels\": [{\"channel\": 1, \"quantity\": \"acceleration\", \"unit\": "
                      "\"m/s^2\", \"node\": 101, \"scale\": 1}, {\"channel\": 2, \"quantity\": "
                      "\"acceleration\", \"unit\": \"m/s^2\", \"node\": 1, \"scale\": 1}],\n" REC_OK
                      "}",
         "exactly one force channel, found 0"},
        {EXAMPLE_HEAD " \"channels\": [{\"channel\": 1, \"quantity\": \"force\", \"unit\": \"N\", "
                      "\"scale\": 1}, {\"channel\": 1, \"quantity\": \"acceleration\", \"unit\": "
                      "\"m/s^2\", \"node\": 1, \"scale\": 1}],\n" REC_OK "}",
         "channels[1].channel: 1 already used"},
        {"{\"format\": \"ema-campaign-1\", \"points\": [{\"node\": 1}, {\"node\": 1}]," CH_OK REC_OK
         "}",
         "points[1].node: 1 already used"},
        {"{\"format\": \"ema-campaign-1\", \"points\": [{\"node\": 1, \"direction\": \"up\"}],"
         CH_OK REC_OK "}",
         "points[0].direction: \"up\""},
        {"{\"format\": \"ema-campaign-1\", \"points\": [{\"node\": 0}]," CH_OK REC_OK "}",
         "points[0].node: 0: expected 1 to"},
        {EXAMPLE_HEAD CH_OK REC_OK ", \"processing\": {\"band_hz\": [300, 20]}}",
         "processing.band_hz: [300, 20]"},
        {EXAMPLE_HEAD CH_OK REC_OK ", \"processing\": {\"trigger_level\": 1.5}}",
         "processing.trigger_level: 1.5: expected 0 < x < 1"},
        {EXAMPLE_HEAD CH_OK REC_OK ", \"processing\": {\"estimator\": \"H3\"}}",
         "processing.estimator: \"H3\""},
        {EXAMPLE_HEAD CH_OK REC_OK ", \"processing\": {\"exp_window_end\": 0}}",
         "processing.exp_window_end: 0: expected 0 < x <= 1"},
        {EXAMPLE_HEAD CH_OK " \"recordings\": []}", "recordings: expected at least one"},
        {"{\"format\": \"ema-campaign-1\", \"frf_type\": \"inertance\"}", "frf_type: \"inertance\""},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        const char *path = write_file("bad.json", cases[i].text);
        ema_campaign *c = (ema_campaign *)1;
        ema_error err;
        ema_error_clear(&err);
        ema_status st = ema_campaign_read(path, &c, &err);
        if (st == EMA_OK || !strstr(err.detail, cases[i].detail) || !strstr(err.detail, path)) {
            print_error("case %zu: status %d, detail \"%s\", expected \"%s\"\n", i, st,
                        err.detail, cases[i].detail);
            fail();
        }
        assert_null(c);
    }
    ema_campaign *c;
    ema_error err;
    assert_int_equal(ema_campaign_read("/nonexistent/campaign.json", &c, &err), EMA_EIO);
    assert_non_null(strstr(err.detail, "/nonexistent/campaign.json"));
}

static int setup(void **state)
{
    (void)state;
    return ema_test_tmpdir(dir, sizeof dir) ? 0 : -1;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(documented_example),
        cmocka_unit_test(sensitivity_and_units),
        cmocka_unit_test(every_error_names_the_place),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
