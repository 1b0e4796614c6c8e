/* fit_wraps.c - wrap objects fitted to meshes put in a model, and the
 * moment arms with the model's wraps and the fitted ones compared
 * (docs/meshes.md, "Moment arms from meshes"). */
#define _POSIX_C_SOURCE 200809L
#include "fit_wraps.h"

#include "cli.h"
#include "tlbf_io.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static json_t *find_named(json_t *arr, const char *name, size_t *at)
{
    for (size_t k = 0; k < json_array_size(arr); ++k) {
        json_t *e = json_array_get(arr, k);
        const char *n = json_string_value(json_object_get(e, "name"));
        if (n && !strcmp(n, name)) {
            *at = k;
            return e;
        }
    }
    return NULL;
}

/* FILE's entries into the model's JSON wrap_objects. */
static int merge(json_t *model, json_t *fits, const char *path, tlbf_error *err)
{
    json_t *mine = json_object_get(fits, "wrap_objects");
    if (!json_is_array(mine) || json_array_size(mine) == 0)
        return tlbf_error_set(err, TLBF_EPARSE, "%s: no \"wrap_objects\" array with entries", path);
    json_t *theirs = json_object_get(model, "wrap_objects");
    if (!theirs) {
        theirs = json_array();
        json_object_set_new(model, "wrap_objects", theirs);
    }
    for (size_t k = 0; k < json_array_size(mine); ++k) {
        json_t *e = json_deep_copy(json_array_get(mine, k));
        const char *name = json_string_value(json_object_get(e, "name"));
        const json_t *rep = json_object_get(e, "replaces");
        if (!json_is_object(e) || !name || (rep && !json_is_string(rep))) {
            json_decref(e);
            return tlbf_error_set(err, TLBF_EPARSE,
                                  "%s: wrap_objects[%zu]: needs a \"name\" string (and "
                                  "\"replaces\", when given, a string)",
                                  path, k);
        }
        const char *target = rep ? json_string_value(rep) : name;
        size_t at = 0;
        if (find_named(theirs, target, &at)) {
            json_object_set_new(e, "name", json_string(target));
            json_object_del(e, "replaces");
            json_array_set_new(theirs, at, e);
        } else if (rep) {
            tlbf_error_set(err, TLBF_EINVAL,
                           "%s: wrap_objects[%zu] '%s': the model has no wrap object '%s' to "
                           "replace",
                           path, k, name, target);
            json_decref(e);
            return TLBF_EINVAL;
        } else
            json_array_append_new(theirs, e);
    }
    return TLBF_OK;
}

int tlbf_cli_apply_fit_wraps(tlbf_model_desc *d, const char *path, tlbf_error *err)
{
    int rc = tlbf_check_input_file(path, "wrap objects file", err);
    if (rc) return rc;
    json_error_t je;
    json_t *fits = json_load_file(path, JSON_REJECT_DUPLICATES, &je);
    if (!fits)
        return tlbf_error_set(err, TLBF_EPARSE, "%s:%d: not valid JSON: %s", path, je.line,
                              je.text);
    char *text = NULL;
    json_t *model = NULL;
    rc = tlbf_model_write_json_string(d, &text, err);
    if (!rc && !(model = json_loads(text, 0, &je)))
        rc = tlbf_error_set(err, TLBF_EPARSE, "the model's own JSON does not read back: %s",
                            je.text);
    free(text);
    text = NULL;
    if (!rc) rc = merge(model, fits, path, err);
    if (!rc && !(text = json_dumps(model, JSON_REAL_PRECISION(17))))
        rc = tlbf_error_set(err, TLBF_ENOMEM, "out of memory merging %s", path);
    json_decref(model);
    json_decref(fits);
    if (rc) return rc;
    tlbf_model_desc merged;
    rc = tlbf_model_read_json_string(text, path, NULL, &merged, err);
    free(text);
    if (rc) {
        tlbf_error_prefix(err, "with the wrap objects of %s: ", path);
        return rc;
    }
    /* the model keeps its own name and source for messages */
    char *source = d->source;
    d->source = merged.source;
    merged.source = source;
    tlbf_model_desc_free(d);
    *d = merged;
    return TLBF_OK;
}

json_t *tlbf_cli_fit_difference_json(const tlbf_ma_result *a, const tlbf_ma_result *b)
{
    json_t *arr = json_array();
    const int ns = a->n_samples < b->n_samples ? a->n_samples : b->n_samples;
    for (int i = 0; i < a->r && i < b->r; ++i) {
        double worst = 0, sum2 = 0, at = 0;
        int counted = 0;
        for (int k = 0; k < ns; ++k) {
            const double dd = b->moment_arm[k * b->r + i] - a->moment_arm[k * a->r + i];
            if (!isfinite(dd)) continue;
            ++counted;
            sum2 += dd * dd;
            if (fabs(dd) > fabs(worst)) {
                worst = dd;
                at = a->q[k];
            }
        }
        json_t *m = json_object();
        json_object_set_new(m, "name", json_string(a->names[i]));
        json_object_set_new(m, "max_difference", json_real(worst));
        json_object_set_new(m, "at_deg", json_real(at * 180.0 / 3.14159265358979323846));
        json_object_set_new(m, "rms_difference", json_real(counted ? sqrt(sum2 / counted) : 0));
        json_array_append_new(arr, m);
    }
    return arr;
}

int tlbf_cli_plot_fit_difference(const char *base, const tlbf_ma_result *a, const tlbf_ma_result *b,
                                 const char *muscles, tlbf_error *err)
{
    (void)muscles; /* the sweep already holds only the muscles asked for */
    const int plotted = a->r < 10 ? a->r : 10, ns = a->n_samples;
    tlbf_plot_series *s = calloc((size_t)(3 * plotted) + 1, sizeof *s);
    double *y = calloc((size_t)(3 * plotted * ns) + 1, sizeof *y);
    double *x = calloc((size_t)ns + 1, sizeof *x);
    char(*labels)[128] = calloc((size_t)(3 * plotted) + 1, sizeof *labels);
    if (!s || !y || !x || !labels) {
        free(s);
        free(y);
        free(x);
        free(labels);
        return tlbf_error_set(err, TLBF_ENOMEM, "momentarms: out of memory");
    }
    for (int k = 0; k < ns; ++k)
        x[k] = a->q[k] * 180.0 / 3.14159265358979323846;
    for (int m = 0; m < plotted; ++m)
        for (int q = 0; q < 3; ++q) {
            double *dst = y + (size_t)(q * plotted + m) * (size_t)ns;
            for (int k = 0; k < ns; ++k) {
                const double ra = a->moment_arm[k * a->r + m], rb = b->moment_arm[k * b->r + m];
                dst[k] = 1000.0 * (q == 0 ? ra : q == 1 ? rb : rb - ra);
            }
            tlbf_plot_series *t = &s[q == 2 ? 2 * plotted + m : 2 * m + q];
            snprintf(labels[q * plotted + m], sizeof labels[0], "%s%s", a->names[m],
                     q == 0       ? " model wraps"
                         : q == 1 ? " fitted wraps"
                                  : "");
            t->x = x;
            t->y = dst;
            t->n = ns;
            t->label = labels[q * plotted + m];
            t->color = 1 + m % 9;
            t->style = q == 1 ? 2 : 1;
        }
    char xlabel[160];
    snprintf(xlabel, sizeof xlabel, "%s (deg)", a->coordinate);
    tlbf_plot_panel panels[2] = {
        {"moment arms: the model's wraps (solid) and the mesh-fitted ones (dashed)", xlabel,
         "moment arm (mm)", 2 * plotted, s},
        {"difference, fitted - model", xlabel, "difference (mm)", plotted, s + 2 * plotted},
    };
    int rc = tlbf_plot_write(base, "moment arms from mesh-fitted wraps", 2, panels, 0, 0, err);
    free(s);
    free(y);
    free(x);
    free(labels);
    return rc;
}
