/* page.c - the scene as the browser viewer's data file (viewer/, docs/views.md):
 * one JavaScript assignment so that index.html opened from disk loads it
 * with a plain <script> tag (browsers refuse fetch() on file:// pages). */
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tlbf_views.h"

static json_t *numbers(const double *v, int n)
{
    json_t *a = json_array();
    for (int k = 0; k < n; ++k)
        json_array_append_new(a, isfinite(v[k]) ? json_real(v[k]) : json_null());
    return a;
}

static json_t *bones_json(const tlbf_scene *sc)
{
    json_t *a = json_array();
    for (int k = 0; k < sc->n_bones; ++k) {
        const tlbf_mesh *m = &sc->bones[k].mesh;
        json_t *b = json_object(), *t = json_array();
        json_object_set_new(b, "body", json_integer(sc->bones[k].body));
        json_object_set_new(b, "file", json_string(sc->bones[k].file));
        json_object_set_new(b, "vertices", numbers(m->vertices, 3 * m->n_vertices));
        for (int i = 0; i < 3 * m->n_triangles; ++i)
            json_array_append_new(t, json_integer(m->triangles[i]));
        json_object_set_new(b, "triangles", t);
        json_array_append_new(a, b);
    }
    return a;
}

static json_t *wraps_json(const tlbf_model_desc *d)
{
    static const char *const types[] = {"sphere", "cylinder", "ellipsoid", "torus"};
    json_t *a = json_array();
    for (int w = 0; w < d->n_wrap_objects; ++w) {
        const tlbf_wrap_object_desc *wo = &d->wrap_objects[w];
        if (!wo->active) continue;
        json_t *o = json_object();
        double R[9];
        tlbf_rotation_from_xyz(wo->frame.rotation_xyz, R);
        json_object_set_new(o, "name", json_string(wo->name));
        json_object_set_new(o, "type", json_string(types[wo->type]));
        json_object_set_new(o, "body", json_integer(wo->body));
        json_object_set_new(o, "R", numbers(R, 9));
        json_object_set_new(o, "p", numbers(wo->frame.translation, 3));
        json_object_set_new(o, "radius", json_real(wo->radius));
        json_object_set_new(o, "length", json_real(wo->length));
        json_object_set_new(o, "radii", numbers(wo->radii, 3));
        json_object_set_new(o, "inner_radius", json_real(wo->inner_radius));
        json_object_set_new(o, "outer_radius", json_real(wo->outer_radius));
        json_array_append_new(a, o);
    }
    return a;
}

static json_t *frame_json(const tlbf_scene *sc, const tlbf_scene_frame *fr)
{
    json_t *o = json_object(), *poses = json_array(), *paths = json_array();
    for (int b = 0; b < sc->n_bodies; ++b) {
        double X[12];
        memcpy(X, fr->body_pose[b].R, 9 * sizeof *X);
        memcpy(X + 9, fr->body_pose[b].p, 3 * sizeof *X);
        json_array_append_new(poses, numbers(X, 12));
    }
    for (int i = 0; i < sc->n_muscles; ++i)
        json_array_append_new(paths,
                              numbers(fr->poly + 3 * fr->poly_start[i],
                                      3 * (fr->poly_start[i + 1] - fr->poly_start[i])));
    json_object_set_new(o, "t", json_real(fr->time));
    json_object_set_new(o, "poses", poses);
    json_object_set_new(o, "paths", paths);
    json_object_set_new(o, "points", numbers(fr->point, 3 * sc->n_points));
    json_object_set_new(o, "length", numbers(fr->length, sc->n_muscles));
    json_object_set_new(o, "moment_arm",
                        numbers(fr->moment_arm, sc->n_muscles * sc->n_independent));
    return o;
}

/* Values of table t's column c at time x (linear; NaN outside the table). */
static double sample(const tlbf_table *t, int c, double x)
{
    if (t->n_rows < 1 || x < t->time[0] - 1e-9 || x > t->time[t->n_rows - 1] + 1e-9) return NAN;
    int k = 0;
    while (k + 1 < t->n_rows && t->time[k + 1] <= x)
        ++k;
    const int k1 = k + 1 < t->n_rows ? k + 1 : k;
    const double dt = t->time[k1] - t->time[k];
    const double w = dt > 0 ? fmin(1, fmax(0, (x - t->time[k]) / dt)) : 0;
    return (1 - w) * t->data[(size_t)k * t->n_cols + c] + w * t->data[(size_t)k1 * t->n_cols + c];
}

/* Per result table, the columns named after muscles, sampled at the frames. */
static json_t *results_json(const tlbf_scene *sc, int n, const tlbf_table *res,
                            const char *const *names)
{
    json_t *a = json_array();
    double *v = malloc(((size_t)sc->n_muscles + 1) * sizeof *v);
    for (int k = 0; v && k < n; ++k) {
        int any = 0;
        for (int i = 0; i < sc->n_muscles; ++i)
            any |= tlbf_table_find(&res[k], tlbf_muscle_set_desc(sc->muscles, i)->name) >= 0;
        if (!any) continue;
        json_t *o = json_object(), *frames = json_array();
        for (int f = 0; f < sc->n_frames; ++f) {
            for (int i = 0; i < sc->n_muscles; ++i) {
                const int c = tlbf_table_find(&res[k], tlbf_muscle_set_desc(sc->muscles, i)->name);
                v[i] = c >= 0 ? sample(&res[k], c, sc->frames[f].time) : NAN;
            }
            json_array_append_new(frames, numbers(v, sc->n_muscles));
        }
        json_object_set_new(o, "name", json_string(names[k]));
        json_object_set_new(o, "values", frames);
        json_array_append_new(a, o);
    }
    free(v);
    return a;
}

int tlbf_scene_write_page_data(const tlbf_scene *sc, const char *path, int n_results,
                               const tlbf_table *results, const char *const *result_names,
                               tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(sc->sys);
    json_t *o = json_object(), *bodies = json_array(), *muscles = json_array();
    json_t *coords = json_array(), *frames = json_array();
    for (int b = 0; b < d->n_bodies; ++b)
        json_array_append_new(bodies, json_string(d->bodies[b].name));
    for (int i = 0; i < sc->n_muscles; ++i) {
        json_t *m = json_object();
        json_object_set_new(m, "name", json_string(tlbf_muscle_set_desc(sc->muscles, i)->name));
        json_object_set_new(m, "n_points",
                            json_integer(tlbf_muscle_set_desc(sc->muscles, i)->n_points));
        json_array_append_new(muscles, m);
    }
    for (int k = 0; k < sc->n_independent; ++k)
        json_array_append_new(coords,
                              json_string(tlbf_system_coordinate_name(
                                  sc->sys, tlbf_muscle_set_independent(sc->muscles, k))));
    for (int f = 0; f < sc->n_frames; ++f)
        json_array_append_new(frames, frame_json(sc, &sc->frames[f]));
    json_object_set_new(o, "model", json_string(d->name ? d->name : ""));
    json_object_set_new(o, "bodies", bodies);
    json_object_set_new(o, "muscles", muscles);
    json_object_set_new(o, "coordinates", coords);
    json_object_set_new(o, "bones", bones_json(sc));
    json_object_set_new(o, "wraps", wraps_json(d));
    json_object_set_new(o, "frames", frames);
    json_object_set_new(o, "results", results_json(sc, n_results, results, result_names));
    char *text = json_dumps(o, JSON_COMPACT | JSON_REAL_PRECISION(7));
    json_decref(o);
    if (!text)
        return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory writing the page data", path);
    FILE *f = fopen(path, "w");
    int ok = f && fprintf(f, "window.TLBF_SCENE = %s;\n", text) > 0;
    if (f && fclose(f)) ok = 0;
    free(text);
    return ok ? TLBF_OK : tlbf_error_set(err, TLBF_EIO, "%s: cannot write the page data", path);
}
