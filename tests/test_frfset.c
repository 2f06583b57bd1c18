/* FRF and mode sets (lib/src/frfset.c): allocation, the documented initial values, FRF type
 * names both ways, point tables. */
#include <string.h>

#include "ema_test.h"
#include "ema/frfset.h"
#include "ema/modes.h"

static void frf_set_alloc(void **state)
{
    (void)state;
    ema_frf_set *s = NULL;
    ema_error err;
    assert_int_equal(ema_frf_set_alloc(&s, 301, 7, 1, &err), EMA_OK);
    assert_int_equal(s->n_freq, 301);
    assert_int_equal(s->n_frf, 7);
    assert_non_null(s->coherence);
    size_t zero = 0;
    for (size_t k = 0; k < 301 * 7; k++)
        zero += s->h[k] == 0 && s->coherence[k] == 0;
    assert_int_equal(zero, 301 * 7);
    for (size_t i = 0; i < 7; i++)
        assert_true(s->resp_node[i] == 0 && s->ref_node[i] == 0 && s->resp_dir[i] == 0 &&
                    s->ref_dir[i] == 0);
    s->f0_hz = 20.0;
    s->df_hz = 0.25;
    assert_close(ema_frf_set_freq(s, 300), 95.0, 0, 0);
    ema_frf_set_free(s);
    assert_int_equal(ema_frf_set_alloc(&s, 10, 2, 0, &err), EMA_OK);
    assert_null(s->coherence);
    ema_frf_set_free(s);
    ema_frf_set_free(NULL);
    /* a size whose product overflows */
    s = (ema_frf_set *)1;
    assert_int_equal(ema_frf_set_alloc(&s, (size_t)1 << 40, (size_t)1 << 40, 0, &err),
                     EMA_ENOMEM);
}

/* Every type by name and back; unknown names refused. */
static void frf_type_names(void **state)
{
    (void)state;
    static const struct {
        ema_frf_type t;
        const char *name;
    } want[] = {{EMA_FRF_ACCELERANCE, "accelerance"},
                {EMA_FRF_MOBILITY, "mobility"},
                {EMA_FRF_RECEPTANCE, "receptance"}};
    for (int i = 0; i < 3; i++) {
        assert_string_equal(ema_frf_type_name(want[i].t), want[i].name);
        ema_frf_type t = (ema_frf_type)99;
        assert_int_equal(ema_frf_type_parse(want[i].name, &t), 0);
        assert_int_equal(t, want[i].t);
    }
    ema_frf_type t = EMA_FRF_MOBILITY;
    assert_int_equal(ema_frf_type_parse("inertance", &t), -1);
    assert_int_equal(ema_frf_type_parse("Accelerance", &t), -1);
    assert_int_equal(ema_frf_type_parse(NULL, &t), -1);
    assert_int_equal(t, EMA_FRF_MOBILITY); /* untouched */
    assert_string_equal(ema_frf_type_name((ema_frf_type)3), "unknown");
}

/* Mode sets start with index 1.., MPC and MPD unknown (NaN), no wavenumber (-1), zero shapes. */
static void mode_set_alloc(void **state)
{
    (void)state;
    ema_mode_set *m = NULL;
    ema_error err;
    assert_int_equal(ema_mode_set_alloc(&m, 4, 9, &err), EMA_OK);
    assert_int_equal(m->n_modes, 4);
    assert_int_equal(m->n_dof, 9);
    for (size_t k = 0; k < 4; k++) {
        assert_int_equal(m->modes[k].index, (int)k + 1);
        assert_true(isnan(m->modes[k].mpc) && isnan(m->modes[k].mpd_deg));
        assert_int_equal(m->modes[k].n, -1);
        for (size_t j = 0; j < 9; j++)
            assert_true(m->modes[k].shape[j] == 0);
    }
    ema_mode_set_free(m);
    assert_int_equal(ema_mode_set_alloc(&m, 3, 0, &err), EMA_EINVAL);
    assert_null(m);
    ema_mode_set_free(NULL);
}

/* Point tables are copied (the caller's array can change afterwards) and looked up by node. */
static void point_tables(void **state)
{
    (void)state;
    ema_point pts[3] = {{11, "T01", "tread", 0.0, EMA_DIR_RADIAL},
                        {12, "T02", "tread", 10.5, EMA_DIR_RADIAL},
                        {101, "D", "sidewall", 0.0, EMA_DIR_RADIAL}};
    ema_frf_set *s = NULL;
    ema_mode_set *m = NULL;
    assert_int_equal(ema_frf_set_alloc(&s, 4, 1, 0, NULL), EMA_OK);
    assert_int_equal(ema_mode_set_alloc(&m, 1, 3, NULL), EMA_OK);
    assert_int_equal(ema_frf_set_set_points(s, pts, 3, NULL), EMA_OK);
    assert_int_equal(ema_mode_set_set_points(m, pts, 3, NULL), EMA_OK);
    pts[1].node = 99;
    pts[1].angle_deg = -1;
    const ema_point *p = ema_frf_set_point(s, 12);
    assert_non_null(p);
    assert_string_equal(p->label, "T02");
    assert_close(p->angle_deg, 10.5, 0, 0);
    p = ema_mode_set_point(m, 101);
    assert_non_null(p);
    assert_string_equal(p->part, "sidewall");
    assert_null(ema_frf_set_point(s, 99));
    assert_null(ema_mode_set_point(m, 13));
    /* replaced by a shorter table, then emptied */
    assert_int_equal(ema_frf_set_set_points(s, pts + 2, 1, NULL), EMA_OK);
    assert_int_equal(s->n_points, 1);
    assert_null(ema_frf_set_point(s, 11));
    assert_non_null(ema_frf_set_point(s, 101));
    assert_int_equal(ema_frf_set_set_points(s, NULL, 0, NULL), EMA_OK);
    assert_null(ema_frf_set_point(s, 101));
    ema_frf_set_free(s);
    ema_mode_set_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(frf_set_alloc),
        cmocka_unit_test(frf_type_names),
        cmocka_unit_test(mode_set_alloc),
        cmocka_unit_test(point_tables),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
