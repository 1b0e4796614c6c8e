/* scene_motion.c - coordinates from .sto/.mot tables into states, and a
 * motion sampled into scene frames (docs/views.md). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tlbf_views.h"

static const double deg = 3.14159265358979323846 / 180.0;

/* For each system coordinate the table column holding it (-1: none), and
 * the factor to radians/metres. Returns the number of columns used. */
static int match_columns(const tlbf_system *sys, const tlbf_table *t, int *column, double *factor)
{
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    const int n = tlbf_system_n(sys);
    int used = 0;
    for (int i = 0; i < n; ++i) {
        const tlbf_coordinate_desc *c = &d->coords[tlbf_system_coordinate_desc(sys, i)];
        column[i] = tlbf_table_find(t, c->name);
        factor[i] = t->in_degrees && c->motion != TLBF_MOTION_TRANSLATIONAL ? deg : 1.0;
        used += column[i] >= 0;
    }
    return used;
}

/* "a, b, c" of the first labels, for messages. */
static void list_labels(const tlbf_table *t, char *buf, size_t size)
{
    buf[0] = '\0';
    size_t len = 0;
    for (int c = 0; c < t->n_cols && len + 1 < size; ++c) {
        int k = snprintf(buf + len, size - len, "%s%s", c ? ", " : "", t->labels[c]);
        if (k < 0 || (size_t)k >= size - len || c == 5) {
            if (c + 1 < t->n_cols) snprintf(buf + len, size - len, ", ...");
            break;
        }
        len += (size_t)k;
    }
}

static int check_matches(const tlbf_system *sys, const tlbf_table *t, const char *path, int used,
                         const int *column, tlbf_notes *notes, tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    if (!used) {
        char labels[256];
        list_labels(t, labels, sizeof labels);
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: none of its columns (%s) is a coordinate of model '%s': a "
                              "motion for another model?",
                              path, labels[0] ? labels : "none", d->name ? d->name : "");
    }
    char missing[512] = "";
    size_t len = 0;
    int n_missing = 0;
    for (int i = 0; i < tlbf_system_n(sys); ++i) {
        if (column[i] >= 0 || tlbf_system_coordinate_is_dependent(sys, i)) continue;
        const int k = len + 8 < sizeof missing
                          ? snprintf(missing + len, sizeof missing - len, "%s%s",
                                     n_missing ? ", " : "", tlbf_system_coordinate_name(sys, i))
                          : -1;
        if (k > 0 && len + (size_t)k < sizeof missing)
            len += (size_t)k;
        else if (len + 4 < sizeof missing)
            memcpy(missing + len, "...", 4), len = sizeof missing; /* full: no more names */
        ++n_missing;
    }
    if (notes && n_missing)
        tlbf_notes_add(notes, "%s: no column for %s %s: kept at %s default%s", path,
                       n_missing > 1 ? "coordinates" : "coordinate", missing,
                       n_missing > 1 ? "their" : "its", n_missing > 1 ? "s" : "");
    return TLBF_OK;
}

/* q of the table at time t (linear between rows). */
static int set_from_table(const tlbf_system *sys, const tlbf_table *tab, const int *column,
                          const double *factor, double t, tlbf_state *st, double *q,
                          tlbf_error *err)
{
    const int n = tlbf_system_n(sys);
    int r = 0;
    while (r + 1 < tab->n_rows && tab->time[r + 1] <= t)
        ++r;
    const int r1 = r + 1 < tab->n_rows ? r + 1 : r;
    const double dt = tab->time[r1] - tab->time[r];
    const double w = dt > 0 ? fmin(1.0, fmax(0.0, (t - tab->time[r]) / dt)) : 0.0;
    tlbf_state_get_q(sys, st, q);
    for (int i = 0; i < n; ++i) {
        if (column[i] < 0) continue;
        const double a = tab->data[(size_t)r * tab->n_cols + column[i]];
        const double b = tab->data[(size_t)r1 * tab->n_cols + column[i]];
        q[i] = factor[i] * ((1 - w) * a + w * b);
        if (!isfinite(q[i]))
            return tlbf_error_set(err, TLBF_EINVAL, "line %d: coordinate '%s' is not finite",
                                  tab->line ? tab->line[r] : r + 1,
                                  tlbf_system_coordinate_name(sys, i));
    }
    int rc = tlbf_state_set_q(sys, st, q, err);
    if (!rc) rc = tlbf_state_set_time(sys, st, t, err);
    if (!rc) rc = tlbf_state_assemble(sys, st, err);
    return rc;
}

int tlbf_scene_state_from_table(const tlbf_system *sys, const tlbf_table *t, const char *path,
                                int row, tlbf_state *st, tlbf_notes *notes, tlbf_error *err)
{
    if (row < 0 || row >= t->n_rows)
        return tlbf_error_set(err, TLBF_EINVAL, "%s: no row %d (the file has %d)", path, row + 1,
                              t->n_rows);
    const int n = tlbf_system_n(sys);
    int *column = calloc((size_t)n + 1, sizeof *column);
    double *factor = calloc((size_t)n + 1, sizeof *factor), *q = calloc((size_t)n + 1, sizeof *q);
    int rc = !column || !factor || !q ? tlbf_error_set(err, TLBF_ENOMEM, "out of memory") : 0;
    if (!rc)
        rc = check_matches(sys, t, path, match_columns(sys, t, column, factor), column, notes, err);
    if (!rc) rc = set_from_table(sys, t, column, factor, t->time[row], st, q, err);
    if (rc && rc != TLBF_EINVAL && rc != TLBF_ENOMEM) tlbf_error_prefix(err, "%s: ", path);
    free(column);
    free(factor);
    free(q);
    return rc;
}

/* Muscle values of `values` at time t (linear), NaN where a muscle has no column. */
static void values_at(const tlbf_table *v, const int *vcol, int r, double t, double *out)
{
    int k = 0;
    while (k + 1 < v->n_rows && v->time[k + 1] <= t)
        ++k;
    const int k1 = k + 1 < v->n_rows ? k + 1 : k;
    const double dt = v->time[k1] - v->time[k];
    const double w = dt > 0 ? fmin(1.0, fmax(0.0, (t - v->time[k]) / dt)) : 0.0;
    for (int i = 0; i < r; ++i)
        out[i] = vcol[i] < 0 ? NAN
                             : (1 - w) * v->data[(size_t)k * v->n_cols + vcol[i]] +
                w * v->data[(size_t)k1 * v->n_cols + vcol[i]];
}

int tlbf_scene_add_motion(tlbf_scene *sc, const tlbf_table *motion, const char *path, double fps,
                          const tlbf_table *values, const char *label, tlbf_notes *notes,
                          tlbf_error *err)
{
    const tlbf_system *sys = sc->sys;
    if (!path) path = motion->name ? motion->name : "motion";
    if (motion->n_rows < 1) return tlbf_error_set(err, TLBF_EINVAL, "%s: no rows", path);
    if (!(fps <= 1e4))
        return tlbf_error_set(err, TLBF_EINVAL, "%g frames per second (at most 1e4)", fps);
    const int n = tlbf_system_n(sys), r = sc->n_muscles;
    const double t0 = motion->time[0], t1 = motion->time[motion->n_rows - 1];
    const long frames = fps > 0 ? (long)floor((t1 - t0) * fps + 1e-9) + 1 : motion->n_rows;
    if (frames > 100000)
        return tlbf_error_set(err, TLBF_EINVAL, "%s: %ld frames (at most 100000: lower --fps)",
                              path, frames);
    int *column = calloc((size_t)n + 1, sizeof *column),
        *vcol = calloc((size_t)r + 1, sizeof *vcol);
    double *factor = calloc((size_t)n + 1, sizeof *factor), *q = calloc((size_t)n + 1, sizeof *q);
    double *val = calloc((size_t)r + 1, sizeof *val);
    tlbf_state *st = NULL;
    int rc = !column || !vcol || !factor || !q || !val
        ? tlbf_error_set(err, TLBF_ENOMEM, "out of memory")
        : 0;
    if (!rc)
        rc = check_matches(sys, motion, path, match_columns(sys, motion, column, factor), column,
                           notes, err);
    if (!rc) rc = tlbf_state_create(sys, &st, err);
    for (int i = 0; !rc && values && i < r; ++i)
        vcol[i] = tlbf_table_find(values, tlbf_muscle_set_desc(sc->muscles, i)->name);
    if (!rc && values && label) {
        free(sc->value_label);
        sc->value_label = tlbf_strdup(label);
    }
    for (long f = 0; !rc && f < frames; ++f) {
        const double t = fps > 0 ? fmin(t1, t0 + (double)f / fps) : motion->time[f];
        rc = set_from_table(sys, motion, column, factor, t, st, q, err);
        if (rc) {
            tlbf_error_prefix(err, "%s: ", path);
            break;
        }
        if (values) values_at(values, vcol, r, t, val);
        rc = tlbf_scene_add_state(sc, st, values ? val : NULL, err);
    }
    tlbf_state_free(st);
    free(column);
    free(vcol);
    free(factor);
    free(q);
    free(val);
    return rc;
}
