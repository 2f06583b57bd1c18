/* Reading and checking `ema-campaign-1` files. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "ema/campaign.h"
#include "internal.h"
#include "json_util.h"

void ema_processing_default(ema_processing *p)
{
    memset(p, 0, sizeof *p);
    p->band_lo_hz = 0.0;
    p->band_hi_hz = 0.0;
    p->estimator = EMA_H1;
    p->trigger_level = 0.1;
    p->pretrigger_s = 0.005;
    p->block_s = 0.0;
    p->force_window_s = 0.0;
    p->exp_window_end = 0.0;
    p->double_hit_level = 0.05;
    p->decay_limit = 0.02;
    p->pulse_drop_db = 20.0;
}

static const char *const estimator_names[] = {"H1", "H2", "Hv"};

const char *ema_estimator_name(ema_estimator e)
{
    return (int)e >= 0 && (int)e < 3 ? estimator_names[e] : "unknown";
}

int ema_estimator_parse(const char *name, ema_estimator *e)
{
    for (int i = 0; i < 3; i++)
        if (name && strcasecmp(name, estimator_names[i]) == 0) {
            *e = (ema_estimator)i;
            return 0;
        }
    return -1;
}

void ema_campaign_free(ema_campaign *c)
{
    if (!c)
        return;
    free(c->points);
    free(c->channels);
    free(c->recordings);
    free(c);
}

const ema_point *ema_campaign_point(const ema_campaign *c, int node)
{
    for (size_t i = 0; i < c->n_points; i++)
        if (c->points[i].node == node)
            return &c->points[i];
    return NULL;
}

static const struct {
    const char *name;
    ema_quantity q;
} quantity_names[] = {
    {"force", EMA_QTY_FORCE},
    {"acceleration", EMA_QTY_ACCELERATION},
    {"velocity", EMA_QTY_VELOCITY},
    {"displacement", EMA_QTY_DISPLACEMENT},
};

/* Units accepted per quantity, with their factor to SI. */
static const struct {
    ema_quantity q;
    const char *unit;
    double factor;
} unit_table[] = {
    {EMA_QTY_FORCE, "N", 1.0},          {EMA_QTY_FORCE, "kN", 1e3},
    {EMA_QTY_FORCE, "lbf", 4.4482216152605},
    {EMA_QTY_ACCELERATION, "m/s^2", 1.0}, {EMA_QTY_ACCELERATION, "m/s2", 1.0},
    {EMA_QTY_ACCELERATION, "g", 9.80665},
    {EMA_QTY_VELOCITY, "m/s", 1.0},     {EMA_QTY_VELOCITY, "mm/s", 1e-3},
    {EMA_QTY_DISPLACEMENT, "m", 1.0},   {EMA_QTY_DISPLACEMENT, "mm", 1e-3},
    {EMA_QTY_DISPLACEMENT, "um", 1e-6},
};

static ema_status read_points(const json_t *root, ema_campaign *c, ema_error *err)
{
    json_t *arr;
    ema_status st = ema_json_get_array(root, "", "points", &arr, err);
    if (st)
        return st;
    size_t n = json_array_size(arr);
    if (n == 0)
        return ema_fail(err, EMA_EFORMAT, "points: expected at least one point");
    c->points = ema_calloc(n, sizeof *c->points);
    if (!c->points)
        return ema_fail(err, EMA_ENOMEM, "points: out of memory");
    c->n_points = n;
    for (size_t i = 0; i < n; i++) {
        char where[32];
        snprintf(where, sizeof where, "points[%zu]", i);
        json_t *o = json_array_get(arr, i);
        if (!json_is_object(o))
            return ema_fail(err, EMA_EFORMAT, "%s: expected an object", where);
        ema_point *p = &c->points[i];
        long long node;
        const char *s;
        if ((st = ema_json_get_int(o, where, "node", &node, err)))
            return st;
        if (node < 1 || node > 99999999)
            return ema_fail(err, EMA_EFORMAT, "%s.node: %lld: expected 1 to 99999999", where,
                            node);
        p->node = (int)node;
        for (size_t j = 0; j < i; j++)
            if (c->points[j].node == p->node)
                return ema_fail(err, EMA_EFORMAT, "%s.node: %d already used by points[%zu]",
                                where, p->node, j);
        s = "";
        if ((st = ema_json_opt_string(o, where, "label", &s, NULL, err)))
            return st;
        ema_strlcpy(p->label, s, sizeof p->label);
        s = "";
        if ((st = ema_json_opt_string(o, where, "part", &s, NULL, err)))
            return st;
        ema_strlcpy(p->part, s, sizeof p->part);
        int present;
        p->angle_deg = NAN;
        if ((st = ema_json_opt_number(o, where, "angle_deg", &p->angle_deg, &present, err)))
            return st;
        s = "radial";
        if ((st = ema_json_opt_string(o, where, "direction", &s, NULL, err)))
            return st;
        if (ema_direction_parse(s, &p->direction) != 0)
            return ema_fail(err, EMA_EFORMAT,
                            "%s.direction: \"%s\": expected radial, tangential, axial (optionally "
                            "signed) or x, y, z",
                            where, s);
    }
    return EMA_OK;
}

static ema_status read_channels(const json_t *root, ema_campaign *c, ema_error *err)
{
    json_t *arr;
    ema_status st = ema_json_get_array(root, "", "channels", &arr, err);
    if (st)
        return st;
    size_t n = json_array_size(arr);
    if (n < 2)
        return ema_fail(err, EMA_EFORMAT,
                        "channels: expected a force channel and at least one response channel");
    c->channels = ema_calloc(n, sizeof *c->channels);
    if (!c->channels)
        return ema_fail(err, EMA_ENOMEM, "channels: out of memory");
    c->n_channels = n;
    size_t n_force = 0;
    for (size_t i = 0; i < n; i++) {
        char where[32];
        snprintf(where, sizeof where, "channels[%zu]", i);
        json_t *o = json_array_get(arr, i);
        if (!json_is_object(o))
            return ema_fail(err, EMA_EFORMAT, "%s: expected an object", where);
        ema_channel *ch = &c->channels[i];
        long long num;
        const char *s;
        if ((st = ema_json_get_int(o, where, "channel", &num, err)))
            return st;
        if (num < 1 || num > 1024)
            return ema_fail(err, EMA_EFORMAT, "%s.channel: %lld: expected 1 to 1024", where, num);
        ch->channel = (int)num;
        for (size_t j = 0; j < i; j++)
            if (c->channels[j].channel == ch->channel)
                return ema_fail(err, EMA_EFORMAT, "%s.channel: %d already used by channels[%zu]",
                                where, ch->channel, j);
        if ((st = ema_json_get_string(o, where, "quantity", &s, err)))
            return st;
        size_t q;
        for (q = 0; q < sizeof quantity_names / sizeof quantity_names[0]; q++)
            if (strcmp(s, quantity_names[q].name) == 0)
                break;
        if (q == sizeof quantity_names / sizeof quantity_names[0])
            return ema_fail(err, EMA_EFORMAT,
                            "%s.quantity: \"%s\": expected force, acceleration, velocity or "
                            "displacement",
                            where, s);
        ch->quantity = quantity_names[q].q;
        if ((st = ema_json_get_string(o, where, "unit", &s, err)))
            return st;
        ch->unit_factor = 0.0;
        for (size_t u = 0; u < sizeof unit_table / sizeof unit_table[0]; u++)
            if (unit_table[u].q == ch->quantity && strcmp(s, unit_table[u].unit) == 0)
                ch->unit_factor = unit_table[u].factor;
        if (ch->unit_factor == 0.0)
            return ema_fail(err, EMA_EFORMAT, "%s.unit: \"%s\": not a unit of %s", where, s,
                            quantity_names[q].name);
        ema_strlcpy(ch->unit, s, sizeof ch->unit);

        int has_scale, has_sens, has_fs;
        double scale = 0, sens = 0, fsv = 0;
        if ((st = ema_json_opt_number(o, where, "scale", &scale, &has_scale, err)) ||
            (st = ema_json_opt_number(o, where, "sensitivity_mv_per_unit", &sens, &has_sens,
                                      err)) ||
            (st = ema_json_opt_number(o, where, "full_scale_v", &fsv, &has_fs, err)))
            return st;
        if (has_scale) {
            if (!(scale > 0))
                return ema_fail(err, EMA_EFORMAT, "%s.scale: %g: expected > 0", where, scale);
            ch->scale = scale;
        } else if (has_sens && has_fs) {
            if (!(sens > 0) || !(fsv > 0))
                return ema_fail(err, EMA_EFORMAT,
                                "%s: sensitivity_mv_per_unit and full_scale_v: expected both > 0",
                                where);
            ch->scale = fsv * 1000.0 / sens;
        } else {
            return ema_fail(err, EMA_EFORMAT,
                            "%s: missing scale (or sensitivity_mv_per_unit with full_scale_v)",
                            where);
        }

        if (ch->quantity == EMA_QTY_FORCE) {
            n_force++;
            c->force_index = i;
            ch->node = 0;
        } else {
            if ((st = ema_json_get_int(o, where, "node", &num, err)))
                return st;
            const ema_point *p = ema_campaign_point(c, (int)num);
            if (!p || num != p->node)
                return ema_fail(err, EMA_EFORMAT, "%s.node: %lld is not among the points", where,
                                num);
            ch->node = p->node;
            ch->direction = p->direction;
            for (size_t j = 0; j < i; j++)
                if (c->channels[j].quantity != EMA_QTY_FORCE && c->channels[j].node == ch->node)
                    return ema_fail(err, EMA_EFORMAT,
                                    "%s.node: %d is already measured by channels[%zu]", where,
                                    ch->node, j);
        }
    }
    if (n_force != 1)
        return ema_fail(err, EMA_EFORMAT, "channels: expected exactly one force channel, found %zu",
                        n_force);
    return EMA_OK;
}

static ema_status read_recordings(const json_t *root, ema_campaign *c, const char *campaign_path,
                                  ema_error *err)
{
    json_t *arr;
    ema_status st = ema_json_get_array(root, "", "recordings", &arr, err);
    if (st)
        return st;
    size_t n = json_array_size(arr);
    if (n == 0)
        return ema_fail(err, EMA_EFORMAT, "recordings: expected at least one recording");
    c->recordings = ema_calloc(n, sizeof *c->recordings);
    if (!c->recordings)
        return ema_fail(err, EMA_ENOMEM, "recordings: out of memory");
    c->n_recordings = n;
    /* folder of the campaign file */
    char dir[4096] = ".";
    const char *slash = strrchr(campaign_path, '/');
    if (slash) {
        size_t len = (size_t)(slash - campaign_path);
        if (len == 0)
            len = 1;
        if (len >= sizeof dir)
            return ema_fail(err, EMA_EINVAL, "campaign path too long");
        memcpy(dir, campaign_path, len);
        dir[len] = '\0';
    }
    for (size_t i = 0; i < n; i++) {
        char where[32];
        snprintf(where, sizeof where, "recordings[%zu]", i);
        json_t *o = json_array_get(arr, i);
        if (!json_is_object(o))
            return ema_fail(err, EMA_EFORMAT, "%s: expected an object", where);
        ema_recording_spec *r = &c->recordings[i];
        const char *file;
        long long node;
        if ((st = ema_json_get_string(o, where, "file", &file, err)) ||
            (st = ema_json_get_int(o, where, "excitation_node", &node, err)))
            return st;
        if (!file[0] || strlen(file) >= sizeof r->file_given)
            return ema_fail(err, EMA_EFORMAT, "%s.file: expected a non-empty path", where);
        ema_strlcpy(r->file_given, file, sizeof r->file_given);
        if (file[0] == '/')
            ema_strlcpy(r->file, file, sizeof r->file);
        else
            snprintf(r->file, sizeof r->file, "%s/%s", dir, file);
        const ema_point *p = ema_campaign_point(c, (int)node);
        if (!p || p->node != node)
            return ema_fail(err, EMA_EFORMAT, "%s.excitation_node: %lld is not among the points",
                            where, node);
        r->excitation_node = p->node;
        r->excitation_dir = p->direction;
    }
    return EMA_OK;
}

static ema_status read_processing(const json_t *root, ema_campaign *c, ema_error *err)
{
    ema_processing *p = &c->processing;
    ema_processing_default(p);
    json_t *o = json_object_get(root, "processing");
    if (!o)
        return EMA_OK;
    if (!json_is_object(o))
        return ema_fail(err, EMA_EFORMAT, "processing: expected an object");
    const char *w = "processing";
    ema_status st;
    json_t *band = json_object_get(o, "band_hz");
    if (band) {
        if (!json_is_array(band) || json_array_size(band) != 2 ||
            !json_is_number(json_array_get(band, 0)) || !json_is_number(json_array_get(band, 1)))
            return ema_fail(err, EMA_EFORMAT, "processing.band_hz: expected [low, high] in Hz");
        p->band_lo_hz = json_number_value(json_array_get(band, 0));
        p->band_hi_hz = json_number_value(json_array_get(band, 1));
        if (!(p->band_lo_hz >= 0) || !(p->band_hi_hz > p->band_lo_hz) || !isfinite(p->band_hi_hz))
            return ema_fail(err, EMA_EFORMAT,
                            "processing.band_hz: [%g, %g]: expected 0 <= low < high", p->band_lo_hz,
                            p->band_hi_hz);
    }
    const char *s;
    int present;
    if ((st = ema_json_opt_string(o, w, "estimator", &s, &present, err)))
        return st;
    if (present && ema_estimator_parse(s, &p->estimator) != 0)
        return ema_fail(err, EMA_EFORMAT, "processing.estimator: \"%s\": expected H1, H2 or Hv",
                        s);
    struct {
        const char *key;
        double *v;
        double lo, hi;
        int lo_open;
        const char *range;
    } nums[] = {
        {"trigger_level", &p->trigger_level, 0, 1, 1, "0 < x < 1"},
        {"pretrigger_s", &p->pretrigger_s, 0, 60, 0, "0 <= x <= 60"},
        {"block_s", &p->block_s, 0, 3600, 1, "0 < x <= 3600"},
        {"force_window_s", &p->force_window_s, 0, 3600, 1, "0 < x <= 3600"},
        {"exp_window_end", &p->exp_window_end, 0, 1, 1, "0 < x <= 1"},
        {"double_hit_level", &p->double_hit_level, 0, 1, 1, "0 < x <= 1"},
        {"decay_limit", &p->decay_limit, 0, 1, 1, "0 < x <= 1"},
        {"pulse_drop_db", &p->pulse_drop_db, 0, 200, 1, "0 < x <= 200"},
    };
    for (size_t i = 0; i < sizeof nums / sizeof nums[0]; i++) {
        double v;
        if ((st = ema_json_opt_number(o, w, nums[i].key, &v, &present, err)))
            return st;
        if (!present)
            continue;
        int ok = (nums[i].lo_open ? v > nums[i].lo : v >= nums[i].lo) && v <= nums[i].hi;
        if (strcmp(nums[i].key, "trigger_level") == 0)
            ok = v > 0 && v < 1;
        if (!ok)
            return ema_fail(err, EMA_EFORMAT, "processing.%s: %g: expected %s", nums[i].key, v,
                            nums[i].range);
        *nums[i].v = v;
    }
    return EMA_OK;
}

ema_status ema_campaign_read(const char *path, ema_campaign **out, ema_error *err)
{
    *out = NULL;
    json_t *root;
    ema_status st = ema_json_load(path, &root, err);
    if (st)
        return st;
    ema_campaign *c = ema_calloc(1, sizeof *c);
    if (!c) {
        json_decref(root);
        return ema_fail(err, EMA_ENOMEM, "%s: out of memory", path);
    }
    ema_strlcpy(c->path, path, sizeof c->path);
    const char *s;
    if ((st = ema_json_get_string(root, "", "format", &s, err)))
        goto fail;
    if (strcmp(s, "ema-campaign-1") != 0) {
        st = ema_fail(err, EMA_EFORMAT, "format: \"%s\": expected \"ema-campaign-1\"", s);
        goto fail;
    }
    s = "";
    if ((st = ema_json_opt_string(root, "", "name", &s, NULL, err)))
        goto fail;
    ema_strlcpy(c->name, s, sizeof c->name);
    s = "accelerance";
    if ((st = ema_json_opt_string(root, "", "frf_type", &s, NULL, err)))
        goto fail;
    if (ema_frf_type_parse(s, &c->frf_type) != 0) {
        st = ema_fail(err, EMA_EFORMAT,
                      "frf_type: \"%s\": expected accelerance, mobility or receptance", s);
        goto fail;
    }
    if ((st = read_points(root, c, err)) || (st = read_channels(root, c, err)) ||
        (st = read_recordings(root, c, path, err)) || (st = read_processing(root, c, err)))
        goto fail;
    json_decref(root);
    *out = c;
    return EMA_OK;
fail:
    ema_error_prefix(err, "%s", path);
    json_decref(root);
    ema_campaign_free(c);
    return st;
}
