/* scenario_read.c - the scenario JSON format (docs/control.md) through
 * jansson. Errors name the file and the element path. */
#include "tlbf_control.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char *dupstr(const char *s)
{
    if (!s) return NULL;
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d) memcpy(d, s, n);
    return d;
}

static void free_strings(char **s, int n)
{
    if (!s) return;
    for (int i = 0; i < n; ++i) free(s[i]);
    free(s);
}

void tlbf_scenario_free(tlbf_scenario *sc)
{
    if (!sc) return;
    free(sc->source); free(sc->name); free(sc->description); free(sc->model);
    free_strings(sc->variants, sc->n_variants);
    free_strings(sc->passive, sc->n_passive);
    for (int i = 0; i < sc->n_passive_variant; ++i)
        free_strings(sc->passive_variant[i], sc->passive_variant_count[i]);
    free(sc->passive_variant);
    free(sc->passive_variant_count);
    free_strings(sc->passive_variant_name, sc->n_passive_variant);
    for (int i = 0; i < sc->n_initial_q; ++i) free(sc->initial_q[i].name);
    for (int i = 0; i < sc->n_initial_u; ++i) free(sc->initial_u[i].name);
    free(sc->initial_q); free(sc->initial_u);
    for (int i = 0; i < sc->n_constraint_force; ++i) free(sc->constraint_force[i].name);
    free(sc->constraint_force);
    for (int i = 0; i < sc->n_tasks; ++i) {
        free(sc->tasks[i].name);
        free_strings(sc->tasks[i].coordinates, sc->tasks[i].coordinates ? sc->tasks[i].rows : 0);
        free(sc->tasks[i].body);
    }
    free(sc->tasks);
    free(sc->figure_name); free(sc->figure_title); free(sc->figure_task_label);
    free_strings(sc->figure_torques, sc->n_figure_torques);
    free_strings(sc->figure_rows, sc->n_figure_rows);
    memset(sc, 0, sizeof *sc);
}

/* ---------------------------------------------------------------- helpers */

typedef struct reader {
    const char *src;
    tlbf_error *err;
} reader;

#define FAIL(r, ...) (tlbf_error_set((r)->err, TLBF_EINVAL, __VA_ARGS__))

static int get_number(reader *r, json_t *v, const char *path, double *out)
{
    if (!json_is_number(v))
        return FAIL(r, "%s: %s must be a number", r->src, path);
    *out = json_number_value(v);
    if (!isfinite(*out)) return FAIL(r, "%s: %s is not finite", r->src, path);
    return 0;
}

static int opt_number(reader *r, json_t *obj, const char *key, const char *path, double *out)
{
    json_t *v = json_object_get(obj, key);
    if (!v) return 0;
    char p[256];
    snprintf(p, sizeof p, "%s.%s", path, key);
    return get_number(r, v, p, out);
}

static int string_array(reader *r, json_t *v, const char *path, char ***out, int *count)
{
    *out = NULL;
    *count = 0;
    if (!json_is_array(v)) return FAIL(r, "%s: %s must be an array of names", r->src, path);
    int n = (int)json_array_size(v);
    char **s = calloc((size_t)(n > 0 ? n : 1), sizeof(char *));
    if (!s) return tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
    for (int i = 0; i < n; ++i) {
        json_t *e = json_array_get(v, (size_t)i);
        if (!json_is_string(e)) {
            free_strings(s, i);
            return FAIL(r, "%s: %s[%d] must be a string", r->src, path, i);
        }
        s[i] = dupstr(json_string_value(e));
    }
    *out = s;
    *count = n;
    return 0;
}

static int name_values(reader *r, json_t *v, const char *path, tlbf_name_value **out, int *count)
{
    *out = NULL;
    *count = 0;
    if (!v) return 0;
    if (!json_is_object(v))
        return FAIL(r, "%s: %s must be an object {\"coordinate\": value}", r->src, path);
    int n = (int)json_object_size(v);
    tlbf_name_value *nv = calloc((size_t)(n > 0 ? n : 1), sizeof *nv);
    if (!nv) return tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
    const char *key;
    json_t *val;
    int i = 0;
    json_object_foreach(v, key, val) {
        char p[256];
        snprintf(p, sizeof p, "%s.%s", path, key);
        nv[i].name = dupstr(key);
        *count = i + 1;
        if (get_number(r, val, p, &nv[i].value)) { *out = nv; return r->err ? r->err->code : TLBF_EINVAL; }
        ++i;
    }
    *out = nv;
    return 0;
}

/* A gain: a number (all rows) or an array of `rows` numbers; must be >= 0. */
static int gains(reader *r, json_t *v, const char *path, int rows, double *out, double def)
{
    if (!v) {
        for (int i = 0; i < rows; ++i) out[i] = def;
        return 0;
    }
    if (json_is_number(v)) {
        for (int i = 0; i < rows; ++i) out[i] = json_number_value(v);
    } else if (json_is_array(v) && (int)json_array_size(v) == rows) {
        for (int i = 0; i < rows; ++i) {
            char p[256];
            snprintf(p, sizeof p, "%s[%d]", path, i);
            if (get_number(r, json_array_get(v, (size_t)i), p, &out[i])) return r->err ? r->err->code : TLBF_EINVAL;
        }
    } else {
        return FAIL(r, "%s: %s must be a number or an array of %d numbers", r->src, path, rows);
    }
    for (int i = 0; i < rows; ++i)
        if (!(out[i] >= 0) || !isfinite(out[i])) {
            if (json_is_array(v))
                return FAIL(r, "%s: %s[%d] = %g: gains must be finite and non-negative", r->src, path, i, out[i]);
            return FAIL(r, "%s: %s = %g: gains must be finite and non-negative", r->src, path, out[i]);
        }
    return 0;
}

static int vec(reader *r, json_t *v, const char *path, int n, double *out)
{
    if (!json_is_array(v) || (int)json_array_size(v) != n)
        return FAIL(r, "%s: %s must be an array of %d numbers", r->src, path, n);
    for (int i = 0; i < n; ++i) {
        char p[256];
        snprintf(p, sizeof p, "%s[%d]", path, i);
        if (get_number(r, json_array_get(v, (size_t)i), p, &out[i])) return r->err ? r->err->code : TLBF_EINVAL;
    }
    return 0;
}

static int read_task(reader *r, json_t *t, int ti, tlbf_scenario_task *tk)
{
    char path[64];
    snprintf(path, sizeof path, "tasks[%d]", ti);
    if (!json_is_object(t)) return FAIL(r, "%s: %s must be an object", r->src, path);
    json_t *name = json_object_get(t, "name");
    char defname[32];
    snprintf(defname, sizeof defname, "task%d", ti);
    tk->name = dupstr(json_is_string(name) ? json_string_value(name) : defname);
    json_t *type = json_object_get(t, "type");
    const char *ty = json_is_string(type) ? json_string_value(type) : NULL;
    if (!ty) return FAIL(r, "%s: %s.type missing (\"coordinates\", \"station\" or \"orientation\")", r->src, path);
    char p[160];
    if (!strcmp(ty, "coordinates")) {
        tk->type = TLBF_TASK_COORDINATES;
        snprintf(p, sizeof p, "%s.coordinates", path);
        int n = 0;
        json_t *c = json_object_get(t, "coordinates");
        if (!c) return FAIL(r, "%s: %s missing", r->src, p);
        if (string_array(r, c, p, &tk->coordinates, &n)) return r->err ? r->err->code : TLBF_EINVAL;
        tk->rows = n;
        if (n < 1 || n > TLBF_TASK_MAX_COORDS)
            return FAIL(r, "%s: %s: %d coordinates (1..%d allowed)", r->src, p, n, TLBF_TASK_MAX_COORDS);
    } else if (!strcmp(ty, "station") || !strcmp(ty, "orientation")) {
        tk->type = !strcmp(ty, "station") ? TLBF_TASK_STATION : TLBF_TASK_ORIENTATION;
        tk->rows = 3;
        json_t *b = json_object_get(t, "body");
        if (!json_is_string(b)) return FAIL(r, "%s: %s.body missing (a body name)", r->src, path);
        tk->body = dupstr(json_string_value(b));
        json_t *pt = json_object_get(t, "point");
        if (pt) {
            snprintf(p, sizeof p, "%s.point", path);
            if (vec(r, pt, p, 3, tk->point)) return r->err ? r->err->code : TLBF_EINVAL;
        }
    } else {
        return FAIL(r, "%s: %s.type '%s' unknown (\"coordinates\", \"station\" or \"orientation\")",
                    r->src, path, ty);
    }
    json_t *goal = json_object_get(t, "goal"), *off = json_object_get(t, "goal_offset");
    if ((goal != NULL) == (off != NULL))
        return FAIL(r, "%s: %s needs exactly one of \"goal\" and \"goal_offset\"", r->src, path);
    tk->goal_is_offset = off != NULL;
    snprintf(p, sizeof p, "%s.%s", path, off ? "goal_offset" : "goal");
    if (vec(r, off ? off : goal, p, tk->rows, tk->goal)) return r->err ? r->err->code : TLBF_EINVAL;
    snprintf(p, sizeof p, "%s.kp", path);
    if (gains(r, json_object_get(t, "kp"), p, tk->rows, tk->kp, 100.0)) return r->err ? r->err->code : TLBF_EINVAL;
    snprintf(p, sizeof p, "%s.kv", path);
    if (gains(r, json_object_get(t, "kv"), p, tk->rows, tk->kv, 20.0)) return r->err ? r->err->code : TLBF_EINVAL;
    json_t *tr = json_object_get(t, "trajectory");
    tk->trajectory = TLBF_TRAJ_STEP;
    if (tr) {
        const char *tt = json_is_string(tr) ? json_string_value(tr)
                         : json_is_object(tr) && json_is_string(json_object_get(tr, "type"))
                             ? json_string_value(json_object_get(tr, "type"))
                             : NULL;
        if (!tt) return FAIL(r, "%s: %s.trajectory must be \"step\" or {\"type\": \"min_jerk\", \"duration\": T}", r->src, path);
        if (!strcmp(tt, "step")) {
            tk->trajectory = TLBF_TRAJ_STEP;
        } else if (!strcmp(tt, "min_jerk")) {
            tk->trajectory = TLBF_TRAJ_MIN_JERK;
            snprintf(p, sizeof p, "%s.trajectory", path);
            tk->trajectory_duration = 0;
            if (json_is_object(tr) && opt_number(r, tr, "duration", p, &tk->trajectory_duration))
                return r->err ? r->err->code : TLBF_EINVAL;
            if (!(tk->trajectory_duration > 0))
                return FAIL(r, "%s: %s.trajectory.duration must be > 0 s", r->src, path);
        } else {
            return FAIL(r, "%s: %s.trajectory type '%s' unknown (\"step\" or \"min_jerk\")", r->src, path, tt);
        }
    }
    return 0;
}

static int parse(reader *r, json_t *root, const char *base_dir, tlbf_scenario *sc)
{
    int rc;
    if (!json_is_object(root)) return FAIL(r, "%s: a scenario must be a JSON object", r->src);
    json_t *v = json_object_get(root, "scenario");
    if (!v) v = json_object_get(root, "name");
    sc->name = dupstr(json_is_string(v) ? json_string_value(v) : "scenario");
    v = json_object_get(root, "description");
    sc->description = dupstr(json_is_string(v) ? json_string_value(v) : "");
    v = json_object_get(root, "model");
    if (!json_is_string(v)) return FAIL(r, "%s: \"model\" missing (path of the model file)", r->src);
    const char *m = json_string_value(v);
    if (m[0] == '/' || !base_dir || !base_dir[0]) {
        sc->model = dupstr(m);
    } else {
        size_t n = strlen(base_dir) + strlen(m) + 2;
        sc->model = malloc(n);
        if (sc->model) snprintf(sc->model, n, "%s/%s", base_dir, m);
    }
    v = json_object_get(root, "variants");
    if (v) {
        if ((rc = string_array(r, v, "variants", &sc->variants, &sc->n_variants))) return rc;
        if (sc->n_variants < 1) return FAIL(r, "%s: \"variants\" is empty", r->src);
    } else {
        sc->n_variants = 1;
        sc->variants = calloc(1, sizeof(char *));
        v = json_object_get(root, "variant");
        if (json_is_string(v)) sc->variants[0] = dupstr(json_string_value(v));
    }
    v = json_object_get(root, "passive");
    if (json_is_array(v)) {
        if ((rc = string_array(r, v, "passive", &sc->passive, &sc->n_passive))) return rc;
    } else if (json_is_object(v)) {
        int n = (int)json_object_size(v);
        sc->passive_variant_name = calloc((size_t)n + 1, sizeof(char *));
        sc->passive_variant_count = calloc((size_t)n + 1, sizeof(int));
        sc->passive_variant = calloc((size_t)n + 1, sizeof(char **));
        const char *key;
        json_t *val;
        json_object_foreach(v, key, val) {
            int i = sc->n_passive_variant;
            char p[160];
            snprintf(p, sizeof p, "passive.%s", key);
            sc->passive_variant_name[i] = dupstr(key);
            sc->n_passive_variant = i + 1;
            if ((rc = string_array(r, val, p, &sc->passive_variant[i], &sc->passive_variant_count[i])))
                return rc;
        }
    } else if (v) {
        return FAIL(r, "%s: \"passive\" must be an array of coordinate names or an object "
                       "{\"variant\": [names]}", r->src);
    }
    json_t *init = json_object_get(root, "initial");
    if (init) {
        if (!json_is_object(init)) return FAIL(r, "%s: \"initial\" must be an object", r->src);
        if ((rc = name_values(r, json_object_get(init, "q"), "initial.q", &sc->initial_q, &sc->n_initial_q)))
            return rc;
        if ((rc = name_values(r, json_object_get(init, "u"), "initial.u", &sc->initial_u, &sc->n_initial_u)))
            return rc;
    }
    json_t *tasks = json_object_get(root, "tasks");
    if (!json_is_array(tasks) || json_array_size(tasks) == 0)
        return FAIL(r, "%s: \"tasks\" missing or empty (an array of task objects)", r->src);
    sc->n_tasks = (int)json_array_size(tasks);
    sc->tasks = calloc((size_t)sc->n_tasks, sizeof *sc->tasks);
    if (!sc->tasks) return tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
    for (int i = 0; i < sc->n_tasks; ++i)
        if ((rc = read_task(r, json_array_get(tasks, (size_t)i), i, &sc->tasks[i]))) return rc;
    if ((rc = name_values(r, json_object_get(root, "constraint_force"), "constraint_force",
                          &sc->constraint_force, &sc->n_constraint_force)))
        return rc;
    json_t *post = json_object_get(root, "posture");
    if (post) {
        if ((rc = opt_number(r, post, "kp", "posture", &sc->posture_kp))) return rc;
        if ((rc = opt_number(r, post, "kv", "posture", &sc->posture_kv))) return rc;
        if (sc->posture_kp < 0 || sc->posture_kv < 0)
            return FAIL(r, "%s: posture gains must be non-negative (kp %g, kv %g)", r->src,
                        sc->posture_kp, sc->posture_kv);
    }
    sc->duration = 1.0;
    if ((rc = opt_number(r, root, "duration", "", &sc->duration))) return rc;
    if (!(sc->duration > 0)) return FAIL(r, "%s: duration must be > 0 s", r->src);
    sc->integrator.accuracy = 1e-8;
    json_t *in = json_object_get(root, "integrator");
    if (in) {
        if ((rc = opt_number(r, in, "accuracy", "integrator", &sc->integrator.accuracy))) return rc;
        if ((rc = opt_number(r, in, "constraint_tolerance", "integrator", &sc->integrator.constraint_tolerance))) return rc;
        if ((rc = opt_number(r, in, "max_step", "integrator", &sc->integrator.max_step))) return rc;
    }
    if (!(sc->integrator.accuracy > 0 && sc->integrator.accuracy < 1) ||
        sc->integrator.constraint_tolerance < 0 || sc->integrator.max_step < 0)
        return FAIL(r, "%s: integrator: accuracy must be in (0, 1), constraint_tolerance and "
                       "max_step >= 0", r->src);
    json_t *ctl = json_object_get(root, "control");
    if (ctl && (rc = opt_number(r, ctl, "rate", "control", &sc->control_rate))) return rc;
    if (sc->control_rate < 0) return FAIL(r, "%s: control.rate must be >= 0 Hz (0: every dynamics evaluation)", r->src);
    sc->output_interval = 0.01;
    sc->plots = 1;
    json_t *out = json_object_get(root, "output");
    if (out) {
        if ((rc = opt_number(r, out, "interval", "output", &sc->output_interval))) return rc;
        json_t *pl = json_object_get(out, "plots");
        if (pl) sc->plots = json_is_true(pl);
    }
    if (!(sc->output_interval > 0)) return FAIL(r, "%s: output.interval must be > 0 s", r->src);
    json_t *dv = json_object_get(root, "divergence");
    if (dv) {
        if ((rc = opt_number(r, dv, "max_task_error", "divergence", &sc->max_task_error))) return rc;
        if ((rc = opt_number(r, dv, "max_constraint_error", "divergence", &sc->max_constraint_error))) return rc;
    }
    json_t *fig = json_object_get(root, "figure");
    if (fig) {
        v = json_object_get(fig, "name");
        sc->figure_name = dupstr(json_is_string(v) ? json_string_value(v) : sc->name);
        v = json_object_get(fig, "title");
        sc->figure_title = dupstr(json_is_string(v) ? json_string_value(v) : sc->name);
        v = json_object_get(fig, "task_label");
        sc->figure_task_label = dupstr(json_is_string(v) ? json_string_value(v) : "angle (rad)");
        v = json_object_get(fig, "torques");
        if (v && (rc = string_array(r, v, "figure.torques", &sc->figure_torques, &sc->n_figure_torques)))
            return rc;
        v = json_object_get(fig, "task_rows");
        if (v && (rc = string_array(r, v, "figure.task_rows", &sc->figure_rows, &sc->n_figure_rows)))
            return rc;
    }
    return 0;
}

int tlbf_scenario_read_string(const char *text, const char *source_name, const char *base_dir,
                              tlbf_scenario *sc, tlbf_error *err)
{
    memset(sc, 0, sizeof *sc);
    const char *src = source_name ? source_name : "<scenario>";
    json_error_t je;
    json_t *root = json_loads(text, 0, &je);
    if (!root)
        return tlbf_error_set(err, TLBF_EPARSE, "%s:%d:%d: %s", src, je.line, je.column, je.text);
    reader r = {src, err};
    sc->source = dupstr(src);
    int rc = parse(&r, root, base_dir, sc);
    json_decref(root);
    if (rc) tlbf_scenario_free(sc);
    return rc;
}

int tlbf_scenario_read(const char *path, tlbf_scenario *sc, tlbf_error *err)
{
    memset(sc, 0, sizeof *sc);
    FILE *f = fopen(path, "rb");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot open the scenario file", path);
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *text = malloc((size_t)(len > 0 ? len : 0) + 1);
    if (!text) { fclose(f); return tlbf_error_set(err, TLBF_ENOMEM, "out of memory"); }
    size_t got = fread(text, 1, (size_t)(len > 0 ? len : 0), f);
    fclose(f);
    text[got] = 0;
    char *dir = dupstr(path);
    char *slash = dir ? strrchr(dir, '/') : NULL;
    if (slash) *slash = 0;
    int rc = tlbf_scenario_read_string(text, path, slash ? dir : ".", sc, err);
    free(dir);
    free(text);
    return rc;
}

int tlbf_scenario_file_is_scenario(const char *path)
{
    size_t n = strlen(path);
    if (n < 5 || strcmp(path + n - 5, ".json")) return 0;
    json_error_t je;
    json_t *root = json_load_file(path, 0, &je);
    if (!root) return 0;
    int is = json_is_object(root) && json_object_get(root, "tasks") != NULL;
    json_decref(root);
    return is;
}
