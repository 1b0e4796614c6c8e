/* posture_scenario.c - posture-prediction scenarios read from JSON
 * (tlbf_analysis.h, "posture scenarios"; docs/prediction.md has the keys).
 * jansson parses; errors say "file:line: element: cause", the line found by
 * looking for the element's key in the text (jansson keeps no lines). */
#define _POSIX_C_SOURCE 200809L
#include "json_reader_internal.h"
#include "tlbf_analysis.h"

#include <jansson.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef json_reader reader;

static int number(reader *r, json_t *v, const char *key, const char *what, double *out)
{
    return json_reader_number(r, v, key, what, 1e6, out);
}

static int vec3(reader *r, json_t *v, const char *key, const char *what, double out[3])
{
    if (!json_is_array(v) || json_array_size(v) != 3)
        return json_reader_fail(r, key, "%s: expected [x, y, z] in metres", what);
    for (int k = 0; k < 3; ++k)
        if (number(r, json_array_get(v, (size_t)k), key, what, &out[k])) return r->err->code;
    return 0;
}

static int body_point(reader *r, json_t *v, const char *key, int *body, double station[3])
{
    static const char *const keys[] = {"body", "point", NULL};
    if (!json_is_object(v)) return json_reader_fail(r, key, "\"%s\": expected {\"body\", \"point\"}", key);
    if (json_reader_check_keys(r, v, key, keys)) return r->err->code;
    const char *name = json_string_value(json_object_get(v, "body"));
    if (!name) return json_reader_fail(r, key, "\"%s\": \"body\" missing (a body name)", key);
    *body = tlbf_model_find_body(r->desc, name);
    if (*body <= 0)
        return json_reader_fail(r, name, "\"%s\": body '%s' is not a moving body of the model %s", key, name,
                    r->desc->source && r->desc->source[0] ? r->desc->source : r->desc->name);
    return vec3(r, json_object_get(v, "point"), key, key, station);
}

static int coordinate_index(reader *r, const char *name, const char *key, int *desc_index)
{
    *desc_index = tlbf_model_find_coordinate(r->desc, name);
    if (*desc_index < 0) return json_reader_fail(r, name, "%s: the model has no coordinate '%s'", key, name);
    return 0;
}

/* "locked": {"name": value}: those coordinates are compiled out at value. */
static int parse_locked(reader *r, json_t *v, tlbf_model_desc *d)
{
    if (!v) return 0;
    if (!json_is_object(v))
        return json_reader_fail(r, "locked", "\"locked\": expected {\"coordinate\": value}");
    const char *key;
    json_t *val;
    json_object_foreach(v, key, val)
    {
        int c;
        double x;
        if (coordinate_index(r, key, "locked", &c) || number(r, val, key, key, &x))
            return r->err->code;
        if (x < d->coords[c].range[0] - 1e-12 || x > d->coords[c].range[1] + 1e-12)
            return json_reader_fail(r, key, "locked: '%s' = %g is outside its range [%g, %g]", key, x,
                        d->coords[c].range[0], d->coords[c].range[1]);
        d->coords[c].locked = 1;
        d->coords[c].default_value = x;
    }
    return 0;
}

static int parse_targets(reader *r, json_t *v, tlbf_posture_scenario *sc)
{
    if (json_is_array(v) && json_array_size(v) > 0) {
        sc->n_targets = (int)json_array_size(v);
        if (!(sc->targets = malloc(3 * (size_t)sc->n_targets * sizeof *sc->targets)))
            return tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
        for (int t = 0; t < sc->n_targets; ++t)
            if (vec3(r, json_array_get(v, (size_t)t), "targets", "targets", sc->targets + 3 * t))
                return r->err->code;
        return 0;
    }
    json_t *g = json_is_object(v) ? json_object_get(v, "grid") : NULL;
    static const char *const axes[] = {"x", "y", "z", NULL};
    if (!g || !json_is_object(g) || json_reader_check_keys(r, g, "targets.grid", axes))
        return r->err->code ? r->err->code
                            : json_reader_fail(r, "targets",
                                   "\"targets\": expected a list of [x, y, z] or "
                                   "{\"grid\": {\"x\": [...], \"y\": [...], \"z\": [...]}}");
    size_t n[3];
    json_t *ax[3];
    for (int k = 0; k < 3; ++k) {
        ax[k] = json_object_get(g, axes[k]);
        n[k] = json_is_array(ax[k]) ? json_array_size(ax[k]) : 0;
        if (n[k] == 0)
            return json_reader_fail(r, "grid", "targets.grid.%s: expected a non-empty list", axes[k]);
    }
    if (n[0] * n[1] * n[2] > 1000000)
        return json_reader_fail(r, "grid", "targets.grid: over a million targets");
    sc->n_targets = (int)(n[0] * n[1] * n[2]);
    if (!(sc->targets = malloc(3 * (size_t)sc->n_targets * sizeof *sc->targets)))
        return tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
    int t = 0;
    for (size_t i = 0; i < n[0]; ++i)
        for (size_t j = 0; j < n[1]; ++j)
            for (size_t k = 0; k < n[2]; ++k, ++t) {
                size_t idx[3] = {i, j, k};
                for (int a = 0; a < 3; ++a)
                    if (number(r, json_array_get(ax[a], idx[a]), "grid", "targets.grid",
                               sc->targets + 3 * t + a))
                        return r->err->code;
            }
    return 0;
}

static int parse_loads(reader *r, json_t *v, tlbf_posture_scenario *sc)
{
    if (!json_is_array(v) || json_array_size(v) == 0)
        return json_reader_fail(r, "loads_kg", "\"loads_kg\": expected a non-empty list of hand loads (kg)");
    sc->n_loads = (int)json_array_size(v);
    if (!(sc->loads = malloc((size_t)sc->n_loads * sizeof *sc->loads)))
        return tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
    for (int l = 0; l < sc->n_loads; ++l) {
        if (number(r, json_array_get(v, (size_t)l), "loads_kg", "loads_kg", &sc->loads[l]))
            return r->err->code;
        if (sc->loads[l] < 0 || sc->loads[l] > 1000)
            return json_reader_fail(r, "loads_kg", "loads_kg[%d] = %g kg: a hand load is 0 to 1000 kg", l,
                        sc->loads[l]);
    }
    return 0;
}

static int parse_parameter(reader *r, json_t *v, tlbf_posture_scenario *sc)
{
    static const char *const keys[] = {"type",  "coordinate", "shoulder", "elbow",
                                       "range", "samples",    "label",    NULL};
    if (!json_is_object(v)) return json_reader_fail(r, "parameter", "\"parameter\": expected an object");
    if (json_reader_check_keys(r, v, "parameter", keys)) return r->err->code;
    const char *type = json_string_value(json_object_get(v, "type"));
    tlbf_posture_parameter *pa = &sc->opt.parameter;
    char label[160];
    if (type && strcmp(type, "swivel") == 0) {
        pa->type = TLBF_POSTURE_PARAM_SWIVEL;
        if (body_point(r, json_object_get(v, "shoulder"), "shoulder", &pa->shoulder_body,
                       pa->shoulder_station) ||
            body_point(r, json_object_get(v, "elbow"), "elbow", &pa->elbow_body, pa->elbow_station))
            return r->err->code;
        snprintf(label, sizeof label, "swivel angle (rad)");
    } else if (type && strcmp(type, "coordinate") == 0) {
        const char *name = json_string_value(json_object_get(v, "coordinate"));
        int c;
        if (!name) return json_reader_fail(r, "parameter", "parameter: \"coordinate\" missing");
        if (coordinate_index(r, name, "parameter.coordinate", &c)) return r->err->code;
        pa->type = TLBF_POSTURE_PARAM_COORDINATE;
        pa->coordinate = c; /* description index until the system exists */
        snprintf(label, sizeof label, "%s (%s)", name,
                 r->desc->coords[c].motion == TLBF_MOTION_TRANSLATIONAL ? "m" : "rad");
    } else {
        return json_reader_fail(r, "type", "parameter.type: expected \"swivel\" or \"coordinate\"");
    }
    json_t *range = json_object_get(v, "range");
    if (!json_is_array(range) || json_array_size(range) != 2 ||
        number(r, json_array_get(range, 0), "range", "parameter.range", &sc->param_lo) ||
        number(r, json_array_get(range, 1), "range", "parameter.range", &sc->param_hi) ||
        !(sc->param_lo < sc->param_hi))
        return r->err->code ? r->err->code
                            : json_reader_fail(r, "range", "parameter.range: expected [low, high], low < high");
    json_t *ns = json_object_get(v, "samples");
    sc->samples = ns ? (int)json_integer_value(ns) : 41;
    if ((ns && !json_is_integer(ns)) || sc->samples < 2 || sc->samples > 100000)
        return json_reader_fail(r, "samples", "parameter.samples: expected an integer from 2 to 100000");
    const char *lab = json_string_value(json_object_get(v, "label"));
    if (!(sc->param_label = tlbf_strdup(lab ? lab : label)))
        return tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
    return 0;
}

static int parse_solver(reader *r, json_t *root, tlbf_posture_scenario *sc)
{
    json_t *qp = json_object_get(root, "qp"), *eff = json_object_get(root, "effort");
    json_t *search = json_object_get(root, "search");
    static const char *const qp_keys[] = {"solver", NULL};
    static const char *const eff_keys[] = {"physiology", "engine", NULL};
    static const char *const search_keys[] = {"step", "resolution", NULL};
    if (qp && (!json_is_object(qp) || json_reader_check_keys(r, qp, "qp", qp_keys)))
        return r->err->code ? r->err->code : json_reader_fail(r, "qp", "\"qp\": expected an object");
    const char *solver = qp ? json_string_value(json_object_get(qp, "solver")) : NULL;
    if (solver && tlbf_qp_solver_from_name(solver, &sc->opt.effort.solver, r->err))
        return json_reader_fail(r, "solver", "qp.solver: %s", r->err->message);
    if (eff && (!json_is_object(eff) || json_reader_check_keys(r, eff, "effort", eff_keys)))
        return r->err->code ? r->err->code : json_reader_fail(r, "effort", "\"effort\": expected an object");
    json_t *phys = eff ? json_object_get(eff, "physiology") : NULL;
    if (phys && !json_is_boolean(phys))
        return json_reader_fail(r, "physiology", "effort.physiology: true or false");
    if (phys) sc->opt.effort.physiology = json_is_true(phys);
    const char *engine = eff ? json_string_value(json_object_get(eff, "engine")) : NULL;
    if (engine) {
        int e = tlbf_path_engine_from_name(engine);
        if (e < 0) return json_reader_fail(r, "engine", "effort.engine: '%s' (analytic or simbody)", engine);
        sc->opt.engine = (tlbf_path_engine)e;
    }
    sc->search_step = 0.05;
    if (search && (!json_is_object(search) || json_reader_check_keys(r, search, "search", search_keys)))
        return r->err->code ? r->err->code : json_reader_fail(r, "search", "\"search\": expected an object");
    json_t *st = search ? json_object_get(search, "step") : NULL;
    json_t *res = search ? json_object_get(search, "resolution") : NULL;
    if (st && (number(r, st, "step", "search.step", &sc->search_step) || sc->search_step <= 0))
        return r->err->code ? r->err->code : json_reader_fail(r, "step", "search.step: must be > 0");
    if (res &&
        (number(r, res, "resolution", "search.resolution", &sc->opt.min_step) ||
         sc->opt.min_step <= 0))
        return r->err->code ? r->err->code : json_reader_fail(r, "resolution", "search.resolution: > 0");
    return 0;
}

/* Names into description indices, then system indices (after the build). */
static int parse_names_values(reader *r, json_t *v, const char *key, int **idx, double **val,
                              int *count)
{
    *count = 0;
    if (!v) return 0;
    int is_list = json_is_array(v);
    if (!is_list && !json_is_object(v))
        return json_reader_fail(r, key, "\"%s\": expected %s", key,
                    strcmp(key, "reserves") == 0 ? "a list of coordinate names"
                                                 : "{\"coordinate\": value}");
    size_t n = is_list ? json_array_size(v) : json_object_size(v);
    *idx = calloc(n + 1, sizeof **idx);
    if (val) *val = calloc(n + 1, sizeof **val);
    if (!*idx || (val && !*val)) return tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
    if (is_list) {
        for (size_t i = 0; i < n; ++i) {
            const char *name = json_string_value(json_array_get(v, i));
            if (!name) return json_reader_fail(r, key, "%s[%zu]: expected a coordinate name", key, i);
            if (coordinate_index(r, name, key, &(*idx)[(*count)++])) return r->err->code;
        }
        return 0;
    }
    const char *name;
    json_t *x;
    json_object_foreach(v, name, x)
    {
        if (coordinate_index(r, name, key, &(*idx)[*count])) return r->err->code;
        if (val && number(r, x, name, name, &(*val)[*count])) return r->err->code;
        ++*count;
    }
    return 0;
}

static int to_system(reader *r, tlbf_posture_scenario *sc, int desc_index, const char *key,
                     int *out)
{
    *out = tlbf_system_coordinate_of_desc(sc->sys, desc_index);
    if (*out < 0)
        return json_reader_fail(r, sc->desc.coords[desc_index].name, "%s: coordinate '%s' is locked", key,
                    sc->desc.coords[desc_index].name);
    return 0;
}

/* Every moving coordinate must be spanned by a muscle or carried by a
 * reserve: otherwise its equilibrium row is 0 = load and no activation holds. */
static int check_spanned(reader *r, tlbf_posture_scenario *sc)
{
    tlbf_posture *ws = NULL;
    int rc = tlbf_posture_create(sc->sys, &sc->opt, &ws, r->err);
    if (rc) return json_reader_fail(r, NULL, "%s", r->err->message);
    int p = tlbf_posture_p(ws), m = tlbf_posture_muscles(ws);
    double *arms = calloc((size_t)(m * p) + 1, sizeof *arms);
    tlbf_state *st = tlbf_posture_state(ws);
    if (!arms) rc = tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
    if (!rc) rc = tlbf_state_set_q(sc->sys, st, sc->q0, r->err);
    if (!rc) rc = tlbf_state_assemble(sc->sys, st, r->err);
    if (!rc) rc = tlbf_muscle_moment_arms(tlbf_posture_muscle_set(ws), st, NULL, arms, r->err);
    for (int j = 0; !rc && j < p; ++j) {
        int c = tlbf_muscle_set_independent(tlbf_posture_muscle_set(ws), j), reserve = 0;
        double big = 0;
        for (int k = 0; k < sc->opt.n_reserves; ++k)
            reserve |= sc->opt.reserves[k] == c;
        for (int i = 0; i < m; ++i)
            big = fmax(big, fabs(arms[i + (size_t)m * j]));
        if (!reserve && !(big > 1e-9)) {
            const char *name = tlbf_system_coordinate_name(sc->sys, c);
            rc = json_reader_fail(r, "locked",
                      "coordinate '%s' moves but no muscle spans it: lock it (\"locked\") or "
                      "carry it by a reserve (\"reserves\")",
                      name);
        }
    }
    free(arms);
    tlbf_posture_free(ws);
    return rc;
}

static int read_file_text(const char *path, char **text, tlbf_error *err)
{
    int rc = tlbf_check_input_file(path, "posture scenario", err);
    if (rc) return rc;
    FILE *f = fopen(path, "rb");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot open", path);
    size_t cap = 4096, len = 0, got;
    char *buf = malloc(cap);
    while (buf && (got = fread(buf + len, 1, cap - len - 1, f)) > 0) {
        len += got;
        if (len + 1 == cap) {
            char *nb = cap < ((size_t)64 << 20) ? realloc(buf, cap * 2) : NULL;
            if (!nb) {
                free(buf);
                buf = NULL;
                break;
            }
            buf = nb;
            cap *= 2;
        }
    }
    fclose(f);
    if (!buf) return tlbf_error_set(err, TLBF_ENOMEM, "%s: too large or out of memory", path);
    buf[len] = 0;
    *text = buf;
    return 0;
}

static int parse_model(reader *r, json_t *root, tlbf_posture_scenario *sc, tlbf_notes *notes)
{
    const char *m = json_string_value(json_object_get(root, "model"));
    const char *variant = json_string_value(json_object_get(root, "variant"));
    const char *name = json_string_value(json_object_get(root, "scenario"));
    const char *desc = json_string_value(json_object_get(root, "description"));
    if (!m)
        return json_reader_fail(r, "model", "\"model\" missing (path of the model, relative to the scenario)");
    const char *slash = strrchr(r->src, '/');
    size_t dir = slash && m[0] != '/' ? (size_t)(slash - r->src + 1) : 0;
    sc->model_path = malloc(dir + strlen(m) + 1);
    sc->name = tlbf_strdup(name ? name : "posture");
    sc->description = tlbf_strdup(desc ? desc : "");
    sc->variant = variant ? tlbf_strdup(variant) : NULL;
    if (!sc->model_path || !sc->name || !sc->description || (variant && !sc->variant))
        return tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
    memcpy(sc->model_path, r->src, dir);
    strcpy(sc->model_path + dir, m);
    int rc = tlbf_model_read(sc->model_path, variant, NULL, &sc->desc, notes, r->err);
    if (rc) return tlbf_error_prefix(r->err, "%s:%d: model: ", r->src, json_reader_line(r, "model"));
    r->desc = &sc->desc;
    return 0;
}

/* A reach scenario needs no family or loads; a posture one needs both. */
static int parse_family_and_loads(reader *r, json_t *root, tlbf_posture_scenario *sc)
{
    json_t *par = json_object_get(root, "parameter"), *loads = json_object_get(root, "loads_kg");
    if (sc->has_reach && !par && !loads) {
        sc->samples = 2;
        sc->param_lo = 0;
        sc->param_hi = 1;
        sc->n_loads = 1;
        sc->loads = calloc(1, sizeof *sc->loads);
        sc->param_label = tlbf_strdup("none");
        return sc->loads && sc->param_label ? 0
                                            : tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
    }
    if (parse_parameter(r, par, sc)) return r->err->code;
    return parse_loads(r, loads, sc);
}

/* "figure": {"points": [{"body", "point"}, ...], "plane": "xy"}: the stick
 * figure of tlbf reach. */
static int parse_figure_points(reader *r, json_t *fig, tlbf_posture_scenario *sc)
{
    static const char *const keys[] = {"title", "points", "plane", NULL};
    sc->figure_plane[0] = 0;
    sc->figure_plane[1] = 1;
    if (!fig) return 0;
    if (!json_is_object(fig) || json_reader_check_keys(r, fig, "figure", keys))
        return r->err->code ? r->err->code : json_reader_fail(r, "figure", "\"figure\": expected an object");
    json_t *pts = json_object_get(fig, "points");
    if (pts && (!json_is_array(pts) || json_array_size(pts) > 16))
        return json_reader_fail(r, "points", "figure.points: a list of at most 16 {\"body\", \"point\"}");
    for (size_t i = 0; pts && i < json_array_size(pts); ++i) {
        if (body_point(r, json_array_get(pts, i), "points", &sc->figure_bodies[i],
                       sc->figure_stations[i]))
            return r->err->code;
        sc->n_figure_points = (int)i + 1;
    }
    const char *plane = json_string_value(json_object_get(fig, "plane"));
    if (plane) {
        if (strlen(plane) != 2 || !strchr("xyz", plane[0]) || !strchr("xyz", plane[1]) ||
            plane[0] == plane[1])
            return json_reader_fail(r, "plane", "figure.plane: two of x, y, z (\"xy\", \"zy\", ...)");
        sc->figure_plane[0] = plane[0] - 'x';
        sc->figure_plane[1] = plane[1] - 'x';
    }
    return 0;
}

/* A number of reach.R1 that must be > 0 (or >= 0 when zero_ok). */
static int r1_number(reader *r, json_t *o, const char *key, int zero_ok, const char *unit,
                     double *out)
{
    json_t *v = json_object_get(o, key);
    if (!v) return 0;
    char what[64];
    snprintf(what, sizeof what, "reach.R1.%s", key);
    if (number(r, v, key, what, out)) return r->err->code;
    if (zero_ok ? *out >= 0 : *out > 0) return 0;
    return json_reader_fail(r, key, "%s = %g: must be %s 0 (%s)", what, *out, zero_ok ? ">=" : ">", unit);
}

/* "R1": {"kp", "kv", "k_U", "kv_posture", "duration", "output_interval",
 * "effort": "lengths" | "activation", "load_kg", "axes": "xyz", "accuracy",
 * "max_steps"} (tlbf_reach_r1_options). */
static int parse_reach_r1(reader *r, json_t *v, tlbf_posture_scenario *sc)
{
    static const char *const keys[] = {
        "kp",     "kv",      "k_U",  "kv_posture", "duration",  "output_interval",
        "effort", "load_kg", "axes", "accuracy",   "max_steps", NULL};
    tlbf_reach_r1_options *o = &sc->reach_r1;
    if (!v) return 0;
    reader sub = *r; /* lines of R1's keys, not of same-named ones before it */
    sub.from = strstr(r->text, "\"R1\"");
    r = &sub;
    if (!json_is_object(v) || json_reader_check_keys(r, v, "reach.R1", keys))
        return r->err->code ? r->err->code : json_reader_fail(r, "R1", "reach.R1: expected an object");
    if (r1_number(r, v, "kp", 0, "1/s^2", &o->kp) || r1_number(r, v, "kv", 0, "1/s", &o->kv) ||
        r1_number(r, v, "k_U", 1, "N m per unit effort per rad", &o->k_U) ||
        r1_number(r, v, "kv_posture", 1, "1/s", &o->kv_posture) ||
        r1_number(r, v, "duration", 0, "s", &o->duration) ||
        r1_number(r, v, "output_interval", 0, "s", &o->output_interval) ||
        r1_number(r, v, "load_kg", 1, "kg", &o->load_kg) ||
        r1_number(r, v, "accuracy", 0, "relative", &o->accuracy))
        return r->err->code;
    if (o->output_interval > o->duration)
        return json_reader_fail(r, "output_interval", "reach.R1.output_interval = %g s: over the %g s run",
                    o->output_interval, o->duration);
    if (o->duration / o->output_interval > 1e6)
        return json_reader_fail(r, "output_interval", "reach.R1.output_interval: over a million samples");
    const char *effort = json_string_value(json_object_get(v, "effort"));
    if (json_object_get(v, "effort") &&
        (!effort || (strcmp(effort, "lengths") != 0 && strcmp(effort, "activation") != 0)))
        return json_reader_fail(r, "effort",
                    "reach.R1.effort: \"lengths\" (the first sum of (91)) or "
                    "\"activation\" (U(q) of eq. (52))");
    if (effort && strcmp(effort, "activation") == 0) o->effort = TLBF_REACH_EFFORT_ACTIVATION;
    json_t *axes = json_object_get(v, "axes");
    if (axes) {
        const char *a = json_string_value(axes);
        int mask = 0, ok = a && a[0];
        for (const char *c = a; ok && *c; ++c) {
            ok = strchr("xyz", *c) && !(mask & (1 << (*c - 'x')));
            if (ok) mask |= 1 << (*c - 'x');
        }
        if (!ok || mask == 0)
            return json_reader_fail(r, "axes",
                        "reach.R1.axes: ground axes of the hand task, e.g. \"xyz\" "
                        "or \"xy\" (each once)");
        o->axes = mask;
    }
    json_t *ms = json_object_get(v, "max_steps");
    if (ms && (!json_is_integer(ms) || json_integer_value(ms) < 1))
        return json_reader_fail(r, "max_steps", "reach.R1.max_steps: a positive integer");
    if (ms) o->max_steps = (long)json_integer_value(ms);
    return 0;
}

/* "reach": {"method", "knots", "duration", "speed_terms": {"coordinate": weight},
 * "max_iterations", "R1"} */
static int parse_reach(reader *r, json_t *v, tlbf_posture_scenario *sc)
{
    static const char *const keys[] = {"method",         "knots", "duration", "speed_terms",
                                       "max_iterations", "R1",    NULL};
    if (!json_is_object(v) || json_reader_check_keys(r, v, "reach", keys))
        return r->err->code ? r->err->code : json_reader_fail(r, "reach", "\"reach\": expected an object");
    tlbf_reach_options_default(&sc->reach);
    tlbf_reach_r1_options_default(&sc->reach_r1);
    const char *method = json_string_value(json_object_get(v, "method"));
    if (json_object_get(v, "method") &&
        (!method || (strcmp(method, "R1") && strcmp(method, "R3") && strcmp(method, "both"))))
        return json_reader_fail(r, "method", "reach.method: \"R1\", \"R3\" or \"both\"");
    sc->reach_method = !method || strcmp(method, "R3") == 0 ? TLBF_REACH_METHOD_R3
        : strcmp(method, "R1") == 0                         ? TLBF_REACH_METHOD_R1
                                                            : TLBF_REACH_METHOD_BOTH;
    json_t *k = json_object_get(v, "knots"), *d = json_object_get(v, "duration");
    json_t *it = json_object_get(v, "max_iterations");
    if (k && (!json_is_integer(k) || json_integer_value(k) < 1 || json_integer_value(k) > 1000))
        return json_reader_fail(r, "knots", "reach.knots: an integer from 1 to 1000");
    if (k) sc->reach.knots = (int)json_integer_value(k);
    if (it && (!json_is_integer(it) || json_integer_value(it) < 1))
        return json_reader_fail(r, "max_iterations", "reach.max_iterations: a positive integer");
    if (it) sc->reach.max_iterations = (int)json_integer_value(it);
    if (d &&
        (number(r, d, "duration", "reach.duration", &sc->reach.duration) ||
         !(sc->reach.duration > 0)))
        return r->err->code ? r->err->code : json_reader_fail(r, "duration", "reach.duration: > 0 s");
    int *idx = NULL, n = 0;
    double *w = NULL;
    int rc = parse_names_values(r, json_object_get(v, "speed_terms"), "speed_terms", &idx, &w, &n);
    if (!rc && n > 0) {
        sc->reach_coords = calloc((size_t)n, sizeof *sc->reach_coords);
        sc->reach_weights = w;
        w = NULL;
        if (!sc->reach_coords) rc = tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
    }
    for (int i = 0; !rc && i < n; ++i)
        rc = to_system(r, sc, idx[i], "speed_terms", &sc->reach_coords[i]);
    sc->reach.n_speed_terms = n;
    sc->reach.speed_coords = sc->reach_coords;
    sc->reach.speed_weights = sc->reach_weights;
    free(idx);
    free(w);
    /* R1 runs as long as R3's movement unless told otherwise, sampled at its knots */
    sc->reach_r1.duration = sc->reach.duration;
    sc->reach_r1.knots = sc->reach.knots;
    sc->reach_r1.n_speed_terms = n;
    sc->reach_r1.speed_coords = sc->reach_coords;
    sc->reach_r1.speed_weights = sc->reach_weights;
    if (!rc) rc = parse_reach_r1(r, json_object_get(v, "R1"), sc);
    if (!rc && fabs(sc->reach_r1.duration - sc->reach.duration) > 1e-12) sc->reach_r1.knots = 0;
    return rc;
}

static int parse_all(reader *r, json_t *root, tlbf_posture_scenario *sc, tlbf_notes *notes)
{
    static const char *const keys[] = {"scenario",  "description", "model",   "variant", "hand",
                                       "locked",    "reserves",    "initial", "targets", "loads_kg",
                                       "parameter", "qp",          "effort",  "search",  "figure",
                                       "reach",     NULL};
    if (!json_is_object(root)) return json_reader_fail(r, NULL, "expected a JSON object");
    json_t *reach = json_object_get(root, "reach");
    sc->has_reach = reach != NULL;
    if (json_reader_check_keys(r, root, "scenario", keys) || parse_model(r, root, sc, notes) ||
        parse_locked(r, json_object_get(root, "locked"), &sc->desc) ||
        body_point(r, json_object_get(root, "hand"), "hand", &sc->opt.hand_body,
                   sc->opt.hand_station) ||
        parse_family_and_loads(r, root, sc) ||
        parse_targets(r, json_object_get(root, "targets"), sc) || parse_solver(r, root, sc) ||
        parse_figure_points(r, json_object_get(root, "figure"), sc))
        return r->err->code;
    json_t *fig = json_object_get(root, "figure");
    const char *title = fig ? json_string_value(json_object_get(fig, "title")) : NULL;
    if (!(sc->figure_title = tlbf_strdup(title ? title : "Effort along the self-motion manifold")))
        return tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
    int *res_idx = NULL, *init_idx = NULL, n_res = 0, n_init = 0, rc;
    double *init_val = NULL;
    rc = parse_names_values(r, json_object_get(root, "reserves"), "reserves", &res_idx, NULL,
                            &n_res);
    if (!rc)
        rc = parse_names_values(r, json_object_get(root, "initial"), "initial", &init_idx,
                                &init_val, &n_init);
    if (!rc) rc = tlbf_system_build(&sc->desc, &sc->sys, r->err);
    int n = sc->sys ? tlbf_system_n(sc->sys) : 0;
    if (!rc && !(sc->q0 = calloc((size_t)n + 1, sizeof *sc->q0)))
        rc = tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
    if (!rc) {
        tlbf_state *st = NULL;
        rc = tlbf_state_create(sc->sys, &st, r->err);
        if (!rc) tlbf_state_get_q(sc->sys, st, sc->q0);
        tlbf_state_free(st);
    }
    for (int k = 0; !rc && k < n_init; ++k) {
        int c;
        rc = to_system(r, sc, init_idx[k], "initial", &c);
        if (!rc) sc->q0[c] = init_val[k];
    }
    if (!rc && n_res > 0 && !(sc->reserves = calloc((size_t)n_res, sizeof *sc->reserves)))
        rc = tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
    for (int k = 0; !rc && k < n_res; ++k)
        rc = to_system(r, sc, res_idx[k], "reserves", &sc->reserves[k]);
    sc->opt.n_reserves = n_res;
    sc->opt.reserves = sc->reserves;
    if (!rc && sc->opt.parameter.type == TLBF_POSTURE_PARAM_COORDINATE &&
        sc->opt.parameter.coordinate >= 0)
        rc = to_system(r, sc, sc->opt.parameter.coordinate, "parameter.coordinate",
                       &sc->opt.parameter.coordinate);
    if (!rc && reach) rc = parse_reach(r, reach, sc);
    if (!rc) rc = check_spanned(r, sc);
    free(res_idx);
    free(init_idx);
    free(init_val);
    return rc;
}

int tlbf_posture_scenario_read(const char *path, tlbf_posture_scenario *sc, tlbf_notes *notes,
                               tlbf_error *err)
{
    memset(sc, 0, sizeof *sc);
    tlbf_posture_options_default(&sc->opt);
    reader r = {.src = path, .err = err};
    tlbf_error local;
    if (!r.err) r.err = &local;
    r.err->code = 0;
    r.err->message[0] = 0;
    int rc = read_file_text(path, &r.text, r.err);
    if (!rc && !(sc->source = tlbf_strdup(path)))
        rc = tlbf_error_set(r.err, TLBF_ENOMEM, "out of memory");
    json_t *root = NULL;
    if (!rc) {
        json_error_t je;
        root = json_loads(r.text, JSON_REJECT_DUPLICATES, &je);
        if (!root)
            rc = tlbf_error_set(r.err, TLBF_EPARSE, "%s:%d:%d: %s", path, je.line, je.column,
                                je.text);
    }
    if (!rc) rc = parse_all(&r, root, sc, notes);
    json_decref(root);
    free(r.text);
    if (rc) tlbf_posture_scenario_free(sc);
    return rc;
}

void tlbf_posture_scenario_free(tlbf_posture_scenario *sc)
{
    if (!sc) return;
    tlbf_system_free(sc->sys);
    tlbf_model_desc_free(&sc->desc);
    free(sc->source);
    free(sc->name);
    free(sc->description);
    free(sc->model_path);
    free(sc->variant);
    free(sc->figure_title);
    free(sc->reserves);
    free(sc->targets);
    free(sc->loads);
    free(sc->q0);
    free(sc->param_label);
    free(sc->reach_coords);
    free(sc->reach_weights);
    memset(sc, 0, sizeof *sc);
}
