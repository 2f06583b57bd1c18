/* The damping fit in the outputs of the diagnosis: the "damping" object of ema-diagnosis-1 and
 * the "Damping" section of its Markdown (docs/formats.md, docs/diagnosis.md). */
#include <math.h>
#include <stdio.h>

#include "ema/tire_effects.h"
#include "tire_damping_private.h"

static const char *fam(int f)
{
    return ema_tire_family_name((ema_tire_family)f);
}

static const char *law(int k)
{
    return ema_tire_damping_law_name(k);
}

static json_t *jnum(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

json_t *ema_tire_damping_json(const ema_tire_damping_result *r, const char *why_none)
{
    json_t *o = json_object(), *cands = json_array();
    if (!o || !cands) {
        json_decref(o), json_decref(cands);
        return NULL;
    }
    int bad = 0;
    if (!r || r->best < 0) {
        bad |= json_object_set_new(o, "best", json_null());
        bad |= json_object_set_new(o, "candidates", cands);
        bad |= json_object_set_new(o, "evidence",
                                   json_string(why_none ? why_none : "no damping law fitted"));
        if (bad) {
            json_decref(o);
            return NULL;
        }
        return o;
    }
    const ema_tire_damping_candidate *ray = &r->cand[EMA_TIRE_LAW_RAYLEIGH];
    bad |= json_object_set_new(o, "best", json_string(law(r->cand[r->best].law)));
    bad |= json_object_set_new(o, "n_modes", json_integer((json_int_t)r->n_modes));
    bad |= json_object_set_new(o, "aicc_margin", json_real(r->aicc_margin));
    json_t *em = json_object(), *tl = json_array(), *tz = json_array();
    bad |= !em || !tl || !tz;
    for (int j = 0; j < EMA_TIRE_TERM_COUNT && tl && tz; j++) {
        if (!((r->terms >> j) & 1u))
            continue;
        json_t *a = (r->terms_without_energy >> j) & 1u ? tz : tl;
        bad |= json_array_append_new(a, json_string(ema_tire_energy_term_name(j)));
    }
    if (em) {
        bad |= json_object_set_new(em, "name",
                                   json_string(ema_tire_effect_name(r->model.effect)));
        bad |= json_object_set_new(em, "n_segments", json_integer(r->n_segments));
        bad |= tl ? json_object_set_new(em, "terms", tl) : -1;
        bad |= tz ? json_object_set_new(em, "terms_without_energy", tz) : -1;
        bad |= json_object_set_new(o, "energy_model", em);
    } else {
        json_decref(tl), json_decref(tz);
    }
    for (size_t k = 0; k < r->n_candidates; k++) {
        const ema_tire_damping_candidate *c = &r->cand[k];
        json_t *jc = json_object(), *pp = json_object();
        if (!jc || !pp) {
            json_decref(jc), json_decref(pp);
            bad = 1;
            break;
        }
        bad |= json_object_set_new(jc, "name", json_string(law(c->law)));
        bad |= json_object_set_new(jc, "fitted", json_boolean(c->ok));
        bad |= json_object_set_new(jc, "n_params", json_integer(c->n_params));
        bad |= json_object_set_new(jc, "rms_error_pts", jnum(c->ok ? c->rms_error_pts : NAN));
        bad |= json_object_set_new(jc, "max_error_pts", jnum(c->ok ? c->max_error_pts : NAN));
        bad |= json_object_set_new(jc, "aicc", jnum(c->ok ? c->aicc : NAN));
        bad |= json_object_set_new(jc, "bic", jnum(c->ok ? c->bic : NAN));
        bad |= json_object_set_new(jc, "cv_rms_error_pts",
                                   jnum(c->ok ? c->cv_rms_error_pts : NAN));
        bad |= json_object_set_new(jc, "delta_aicc_rayleigh",
                                   jnum(c->ok && ray->ok ? c->aicc - ray->aicc : NAN));
        for (int j = 0; c->ok && j < c->n_params; j++) {
            json_t *v = json_object();
            if (!v) {
                bad = 1;
                break;
            }
            bad |= json_object_set_new(v, "value", jnum(c->value[j]));
            bad |= json_object_set_new(v, "std_error", jnum(c->std_error[j]));
            bad |= json_object_set_new(v, "at_bound", json_boolean(c->at_bound[j]));
            bad |= json_object_set_new(pp, c->param_name[j], v);
        }
        bad |= json_object_set_new(jc, "params", pp);
        bad |= json_array_append_new(cands, jc);
    }
    bad |= json_object_set_new(o, "candidates", cands);
    const ema_tire_damping_candidate *b = &r->cand[r->best];
    json_t *modes = json_array();
    for (size_t i = 0; modes && i < r->n_modes; i++) {
        const ema_tire_measured_mode *mm = &r->modes[i];
        json_t *jm = json_object(), *fr = json_object();
        if (!jm || !fr) {
            json_decref(jm), json_decref(fr);
            bad = 1;
            break;
        }
        bad |= json_object_set_new(jm, "order", json_integer(mm->order));
        bad |= json_object_set_new(jm, "family", json_string(fam(mm->family)));
        bad |= json_object_set_new(jm, "n", json_integer(mm->n));
        bad |= json_object_set_new(jm, "frequency_hz", jnum(mm->frequency_hz));
        bad |= json_object_set_new(jm, "measured_pct", jnum(100.0 * mm->damping_ratio));
        bad |= json_object_set_new(jm, "rayleigh_pct",
                                   jnum(ray->ok ? 100.0 * ray->predicted[i] : NAN));
        bad |= json_object_set_new(jm, "best_pct", jnum(100.0 * b->predicted[i]));
        json_t *pl = json_object();
        for (size_t k = 0; pl && k < r->n_candidates; k++)
            if (r->cand[k].ok)
                bad |= json_object_set_new(pl, law(r->cand[k].law),
                                           jnum(100.0 * r->cand[k].predicted[i]));
        bad |= pl ? json_object_set_new(jm, "predicted_pct", pl) : -1;
        for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++)
            if ((r->terms >> j) & 1u)
                bad |= json_object_set_new(fr, ema_tire_energy_term_name(j),
                                           jnum(r->fraction[i * EMA_TIRE_TERM_COUNT + j]));
        bad |= json_object_set_new(jm, "energy_fractions", fr);
        bad |= json_array_append_new(modes, jm);
    }
    bad |= modes ? json_object_set_new(o, "modes", modes) : -1;
    bad |= json_object_set_new(o, "evidence", json_string(r->evidence));
    if (bad) {
        json_decref(o);
        return NULL;
    }
    return o;
}

void ema_tire_damping_md(FILE *f, const ema_tire_damping_result *r, const char *why_none)
{
    fprintf(f, "\n## Damping\n\n");
    if (!r || r->best < 0) {
        fprintf(f, "%s\n", why_none ? why_none : "No damping law fitted.");
        return;
    }
    const ema_tire_damping_candidate *ray = &r->cand[EMA_TIRE_LAW_RAYLEIGH],
                                     *b = &r->cand[r->best];
    fprintf(f, "Best: **%s**\n\n%s\n\n", law(b->law), r->evidence);
    fprintf(f, "Damping ratios in percentage points (pts); the law with the lowest AICc is named "
            "unless one with fewer parameters is within %.3g of it. Loss factors and "
            "coefficients with their standard errors; \"at bound\" = held at 0 by the fit.\n\n",
            r->aicc_margin);
    fprintf(f, "| law | parameters | RMS pts | max pts | AICc | dAICc vs rayleigh | BIC | CV RMS "
            "pts | values |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for (size_t k = 0; k < r->n_candidates; k++) {
        const ema_tire_damping_candidate *c = &r->cand[k];
        if (!c->ok) {
            fprintf(f, "| %s | %d | not fitted | | | | | | |\n", law(c->law), c->n_params);
            continue;
        }
        fprintf(f, "| %s | %d | %.3f | %.3f | %.1f | %+.1f | %.1f | %.3f | ", law(c->law),
                c->n_params, c->rms_error_pts, c->max_error_pts, c->aicc,
                ray->ok ? c->aicc - ray->aicc : NAN, c->bic, c->cv_rms_error_pts);
        for (int j = 0; j < c->n_params; j++) {
            if (c->at_bound[j])
                fprintf(f, "%s%s = 0 (at bound)", j ? ", " : "", c->param_name[j]);
            else
                fprintf(f, "%s%s = %.4g +- %.2g", j ? ", " : "", c->param_name[j], c->value[j],
                        c->std_error[j]);
        }
        fprintf(f, " |\n");
    }
    unsigned used = r->terms & ~r->terms_without_energy;
    fprintf(f, "\nPer mode: damping ratios (%%) of every law fitted; strain-energy fractions of the "
            "%s model (%s).\n\n| family | n | Hz | measured %% |",
            ema_tire_effect_name(r->model.effect),
            r->n_segments ? "finite-difference symbols" : "continuous");
    int cols = 4;
    for (size_t k = 0; k < r->n_candidates; k++)
        if (r->cand[k].ok)
            fprintf(f, " %s %% |", law(r->cand[k].law)), cols++;
    for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++)
        if ((used >> j) & 1u)
            fprintf(f, " U_%s/U |", ema_tire_energy_term_name(j)), cols++;
    fprintf(f, "\n|");
    for (int c = 0; c < cols; c++)
        fprintf(f, " --- |");
    fprintf(f, "\n");
    for (size_t i = 0; i < r->n_modes; i++) {
        const ema_tire_measured_mode *mm = &r->modes[i];
        fprintf(f, "| %s | %d | %.3f | %.2f |", fam(mm->family), mm->n, mm->frequency_hz,
                100.0 * mm->damping_ratio);
        for (size_t k = 0; k < r->n_candidates; k++)
            if (r->cand[k].ok)
                fprintf(f, " %.2f |", 100.0 * r->cand[k].predicted[i]);
        for (int j = 0; j < EMA_TIRE_TERM_COUNT; j++)
            if ((used >> j) & 1u)
                fprintf(f, " %.3f |", r->fraction[i * EMA_TIRE_TERM_COUNT + j]);
        fprintf(f, "\n");
    }
}
