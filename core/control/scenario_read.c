/* scenario_read.c - the scenario JSON format (docs/control.md) through
 * jansson. Errors name the file, the line and the element path; unknown keys
 * are errors at every level, values outside the accepted ranges
 * (docs/limits.md) are errors, and so are output names that would leave the
 * output folder. */
#include "tlbf_control.h"

#include <jansson.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void free_strings(char **s, int n)
{
    if (!s) return;
    for (int i = 0; i < n; ++i)
        free(s[i]);
    free(s);
}

void tlbf_scenario_free(tlbf_scenario *sc)
{
    if (!sc) return;
    free(sc->source);
    free(sc->name);
    free(sc->description);
    free(sc->model);
    free_strings(sc->variants, sc->n_variants);
    free_strings(sc->passive, sc->n_passive);
    for (int i = 0; i < sc->n_passive_variant; ++i)
        free_strings(sc->passive_variant[i], sc->passive_variant_count[i]);
    free(sc->passive_variant);
    free(sc->passive_variant_count);
    free_strings(sc->passive_variant_name, sc->n_passive_variant);
    for (int i = 0; i < sc->n_initial_q; ++i)
        free(sc->initial_q[i].name);
    for (int i = 0; i < sc->n_initial_u; ++i)
        free(sc->initial_u[i].name);
    free(sc->initial_q);
    free(sc->initial_u);
    for (int i = 0; i < sc->n_constraint_force; ++i)
        free(sc->constraint_force[i].name);
    free(sc->constraint_force);
    for (int i = 0; i < sc->n_tasks; ++i) {
        free(sc->tasks[i].name);
        free_strings(sc->tasks[i].coordinates, sc->tasks[i].coordinates ? sc->tasks[i].rows : 0);
        free(sc->tasks[i].body);
    }
    free(sc->tasks);
    free(sc->figure_name);
    free(sc->figure_title);
    free(sc->figure_task_label);
    free_strings(sc->figure_torques, sc->n_figure_torques);
    free_strings(sc->figure_rows, sc->n_figure_rows);
    free_strings(sc->torque_actuators, sc->n_torque_actuators);
    free_strings(sc->reserves, sc->n_reserves);
    memset(sc, 0, sizeof *sc);
}

int tlbf_output_name_check(const char *name, const char *what, tlbf_error *err)
{
    if (!name || !name[0])
        return tlbf_error_set(err, TLBF_EINVAL, "%s is empty: it names output files", what);
    const char *why = NULL;
    if (strchr(name, '/') || strchr(name, '\\'))
        why = name[0] == '/' ? "is an absolute path" : "contains a path separator";
    else if (strstr(name, ".."))
        why = "contains '..'";
    for (const unsigned char *c = (const unsigned char *)name; *c && !why; ++c)
        if (*c < 0x20 || *c == 0x7f) why = "contains a control character";
    if (why)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s '%.200s' %s: output names must stay inside the output folder "
                              "(letters, digits, '_', '-', '.'; no '/' or '..')",
                              what, name, why);
    return 0;
}

/* ------------------------------------------------- where a key is written */

/* jansson keeps no positions for decoded values, and no library we use
 * reports them, so this small scanner walks the (already validated) text to
 * the key at a path like "tasks[1].trajectory.duration" and returns its line. */
typedef struct scan {
    const char *p;
    int line;
} scan;

static void skip_space(scan *s)
{
    while (*s->p == ' ' || *s->p == '\t' || *s->p == '\r' || *s->p == '\n') {
        if (*s->p == '\n') ++s->line;
        ++s->p;
    }
}

static int skip_string(scan *s, const char **start, size_t *len)
{
    if (*s->p != '"') return -1;
    const char *b = ++s->p;
    while (*s->p && *s->p != '"')
        s->p += s->p[0] == '\\' && s->p[1] ? 2 : 1;
    if (!*s->p) return -1;
    if (start) *start = b;
    if (len) *len = (size_t)(s->p - b);
    ++s->p;
    return 0;
}

static int skip_value(scan *s, int depth)
{
    skip_space(s);
    if (*s->p == '"') return skip_string(s, NULL, NULL);
    if (*s->p != '{' && *s->p != '[') {
        while (*s->p && !strchr(",]} \t\r\n", *s->p))
            ++s->p;
        return 0;
    }
    char close = *s->p == '{' ? '}' : ']';
    if (depth > 512) return -1;
    ++s->p;
    for (;;) {
        skip_space(s);
        if (*s->p == close) {
            ++s->p;
            return 0;
        }
        if (close == '}') {
            if (skip_string(s, NULL, NULL)) return -1;
            skip_space(s);
            if (*s->p++ != ':') return -1;
        }
        if (skip_value(s, depth + 1)) return -1;
        skip_space(s);
        if (*s->p == ',')
            ++s->p;
        else if (*s->p != close)
            return -1;
    }
}

/* s at an object: move to the value of member `name`; its key's line in *line. */
static int enter_member(scan *s, const char *name, size_t len, int *line)
{
    skip_space(s);
    if (*s->p++ != '{') return -1;
    for (;;) {
        skip_space(s);
        const char *k;
        size_t kl;
        int at = s->line;
        if (skip_string(s, &k, &kl)) return -1;
        skip_space(s);
        if (*s->p++ != ':') return -1;
        if (kl == len && !memcmp(k, name, len)) {
            *line = at;
            return 0;
        }
        if (skip_value(s, 0)) return -1;
        skip_space(s);
        if (*s->p++ != ',') return -1;
    }
}

static int enter_element(scan *s, long index, int *line)
{
    skip_space(s);
    if (*s->p++ != '[') return -1;
    for (long i = 0; i < index; ++i) {
        if (skip_value(s, 0)) return -1;
        skip_space(s);
        if (*s->p++ != ',') return -1;
    }
    skip_space(s);
    *line = s->line;
    return 0;
}

/* Line of the element at `path` ("" is the top level), 0 if not found. */
static int path_line(const char *text, const char *path)
{
    scan s = {text, 1};
    int line = 1;
    const char *p = path;
    while (*p) {
        size_t n = strcspn(p, ".[");
        if (n > 0 && enter_member(&s, p, n, &line)) return 0;
        p += n;
        while (*p == '[') {
            char *end;
            long idx = strtol(p + 1, &end, 10);
            if (*end != ']' || enter_element(&s, idx, &line)) return 0;
            p = end + 1;
        }
        if (*p == '.') ++p;
    }
    return line;
}

/* ---------------------------------------------------------------- helpers */

typedef struct reader {
    const char *src;
    const char *text;
    tlbf_error *err;
} reader;

/* "file:line: message" with the line of `path`, code TLBF_EINVAL unless given. */
static int fail_code(reader *r, int code, const char *path, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
static int fail_code(reader *r, int code, const char *path, const char *fmt, ...)
{
    char msg[TLBF_ERROR_MESSAGE_SIZE];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    int line = path ? path_line(r->text, path) : 0;
    if (line > 0) return tlbf_error_set(r->err, code, "%.300s:%d: %.700s", r->src, line, msg);
    return tlbf_error_set(r->err, code, "%.300s: %.700s", r->src, msg);
}
#define FAIL(r, path, ...) fail_code((r), TLBF_EINVAL, (path), __VA_ARGS__)
#define NOMEM(r) tlbf_error_set((r)->err, TLBF_ENOMEM, "out of memory")
#define RC(r) ((r)->err ? (r)->err->code : TLBF_EINVAL)

/* Levenshtein distance (hand-written: a dozen lines, no library needed) of
 * two short keys, for "did you mean" suggestions. */
static int edit_distance(const char *a, const char *b)
{
    int la = (int)strlen(a), lb = (int)strlen(b);
    if (la > 63 || lb > 63) return 64;
    int row[64];
    for (int j = 0; j <= lb; ++j)
        row[j] = j;
    for (int i = 1; i <= la; ++i) {
        int diag = row[0];
        row[0] = i;
        for (int j = 1; j <= lb; ++j) {
            int up = row[j];
            int best = diag + (a[i - 1] != b[j - 1]);
            if (up + 1 < best) best = up + 1;
            if (row[j - 1] + 1 < best) best = row[j - 1] + 1;
            row[j] = best;
            diag = up;
        }
    }
    return row[lb];
}

static void join_path(char *out, size_t size, const char *path, const char *key)
{
    snprintf(out, size, "%s%s%s", path, path[0] ? "." : "", key);
}

/* Every key of obj must be in allowed (NULL-terminated). */
static int check_keys(reader *r, json_t *obj, const char *path, const char *const *allowed)
{
    const char *key;
    json_t *val;
    json_object_foreach(obj, key, val)
    {
        int known = 0, best = 3;
        const char *suggest = NULL;
        for (const char *const *a = allowed; *a && !known; ++a) {
            known = !strcmp(key, *a);
            int d = edit_distance(key, *a);
            if (d < best && d < (int)strlen(key)) {
                best = d;
                suggest = *a;
            }
        }
        if (known) continue;
        char list[400] = "", full[256], hint[96] = "";
        size_t len = 0;
        for (const char *const *a = allowed; *a && len < sizeof list; ++a)
            len += (size_t)snprintf(list + len, sizeof list - len, "%s%s", len ? ", " : "", *a);
        if (suggest) snprintf(hint, sizeof hint, " (did you mean '%s'?)", suggest);
        join_path(full, sizeof full, path, key);
        return FAIL(r, full, "unknown key '%.80s' in %s%s; allowed: %s", key,
                    path[0] ? path : "the scenario", hint, list);
    }
    return 0;
}

static int get_number(reader *r, json_t *v, const char *path, double *out)
{
    if (!json_is_number(v)) return FAIL(r, path, "%s must be a number", path);
    *out = json_number_value(v);
    if (!isfinite(*out)) return FAIL(r, path, "%s is not finite", path);
    return 0;
}

/* A number in [lo, hi] (or exactly 0 when zero_ok). */
static int get_in_range(reader *r, json_t *v, const char *path, double lo, double hi, int zero_ok,
                        const char *unit, double *out)
{
    if (get_number(r, v, path, out)) return RC(r);
    if ((*out >= lo && *out <= hi) || (zero_ok && *out == 0)) return 0;
    return FAIL(r, path, "%s = %g is outside the accepted range %s[%g, %g]%s%s (docs/limits.md)",
                path, *out, zero_ok ? "0 or " : "", lo, hi, unit[0] ? " " : "", unit);
}

static int opt_in_range(reader *r, json_t *obj, const char *key, const char *parent, double lo,
                        double hi, int zero_ok, const char *unit, double *out)
{
    json_t *v = json_object_get(obj, key);
    if (!v) return 0;
    char p[256];
    join_path(p, sizeof p, parent, key);
    return get_in_range(r, v, p, lo, hi, zero_ok, unit, out);
}

/* An optional string member (NULL when absent); non-strings are errors. */
static int opt_string(reader *r, json_t *obj, const char *key, const char *parent, const char **out)
{
    json_t *v = json_object_get(obj, key);
    *out = NULL;
    if (!v) return 0;
    char p[256];
    join_path(p, sizeof p, parent, key);
    if (!json_is_string(v)) return FAIL(r, p, "%s must be a string", p);
    *out = json_string_value(v);
    return 0;
}

static int object_or_absent(reader *r, json_t *v, const char *path)
{
    return !v || json_is_object(v) ? 0 : FAIL(r, path, "%s must be an object", path);
}

static int string_array(reader *r, json_t *v, const char *path, char ***out, int *count)
{
    *out = NULL;
    *count = 0;
    if (!json_is_array(v)) return FAIL(r, path, "%s must be an array of names", path);
    int n = (int)json_array_size(v);
    char **s = calloc((size_t)(n > 0 ? n : 1), sizeof(char *));
    if (!s) return NOMEM(r);
    for (int i = 0; i < n; ++i) {
        json_t *e = json_array_get(v, (size_t)i);
        char p[256];
        snprintf(p, sizeof p, "%s[%d]", path, i);
        if (!json_is_string(e)) {
            free_strings(s, i);
            return FAIL(r, p, "%s must be a string", p);
        }
        if (!(s[i] = tlbf_strdup(json_string_value(e)))) {
            free_strings(s, i);
            return NOMEM(r);
        }
    }
    *out = s;
    *count = n;
    return 0;
}

/* {"name": value} with every value in [-bound, bound]. */
static int name_values(reader *r, json_t *v, const char *path, double bound, const char *unit,
                       tlbf_name_value **out, int *count)
{
    *out = NULL;
    *count = 0;
    if (!v) return 0;
    if (!json_is_object(v))
        return FAIL(r, path, "%s must be an object {\"coordinate\": value}", path);
    int n = (int)json_object_size(v);
    tlbf_name_value *nv = calloc((size_t)(n > 0 ? n : 1), sizeof *nv);
    if (!nv) return NOMEM(r);
    *out = nv;
    const char *key;
    json_t *val;
    json_object_foreach(v, key, val)
    {
        char p[256];
        join_path(p, sizeof p, path, key);
        tlbf_name_value *e = &nv[(*count)++];
        if (!(e->name = tlbf_strdup(key))) return NOMEM(r);
        if (get_in_range(r, val, p, -bound, bound, 0, unit, &e->value)) return RC(r);
    }
    return 0;
}

/* A gain: a number (all rows) or an array of `rows` numbers, in [0, max]. */
static int gains(reader *r, json_t *v, const char *path, int rows, double *out, double def,
                 double max, const char *unit)
{
    if (!v) {
        for (int i = 0; i < rows; ++i)
            out[i] = def;
        return 0;
    }
    if (json_is_number(v)) {
        for (int i = 0; i < rows; ++i)
            out[i] = json_number_value(v);
    } else if (json_is_array(v) && (int)json_array_size(v) == rows) {
        for (int i = 0; i < rows; ++i) {
            char p[256];
            snprintf(p, sizeof p, "%s[%d]", path, i);
            if (get_number(r, json_array_get(v, (size_t)i), p, &out[i])) return RC(r);
        }
    } else {
        return FAIL(r, path, "%s must be a number or an array of %d numbers", path, rows);
    }
    for (int i = 0; i < rows; ++i) {
        char p[256];
        snprintf(p, sizeof p, json_is_array(v) ? "%s[%d]" : "%s", path, i);
        if (!(out[i] >= 0) || !isfinite(out[i]))
            return FAIL(r, path, "%s = %g: gains must be finite and non-negative", p, out[i]);
        if (out[i] > max)
            return FAIL(r, path,
                        "%s = %g is outside the accepted range [0, %g] %s (docs/limits.md)", p,
                        out[i], max, unit);
    }
    return 0;
}

static int vec(reader *r, json_t *v, const char *path, int n, double bound, double *out)
{
    if (!json_is_array(v) || (int)json_array_size(v) != n)
        return FAIL(r, path, "%s must be an array of %d numbers", path, n);
    for (int i = 0; i < n; ++i) {
        char p[256];
        snprintf(p, sizeof p, "%s[%d]", path, i);
        if (get_in_range(r, json_array_get(v, (size_t)i), p, -bound, bound, 0, "", &out[i]))
            return RC(r);
    }
    return 0;
}

/* ------------------------------------------------------------------ tasks */

static const char *const task_keys_coordinates[] = {
    "name", "type", "coordinates", "goal", "goal_offset", "kp", "kv", "trajectory", NULL};
static const char *const task_keys_body[] = {"name",        "type", "body", "point",      "goal",
                                             "goal_offset", "kp",   "kv",   "trajectory", NULL};

/* The kind of task and what it acts on (coordinates, or a body and point). */
static int read_task_target(reader *r, json_t *t, const char *path, tlbf_scenario_task *tk)
{
    char p[160];
    const char *ty = NULL;
    if (opt_string(r, t, "type", path, &ty)) return RC(r);
    if (!ty)
        return FAIL(r, path, "%s.type missing (\"coordinates\", \"station\" or \"orientation\")",
                    path);
    snprintf(p, sizeof p, "%s.type", path);
    if (!strcmp(ty, "coordinates")) {
        if (check_keys(r, t, path, task_keys_coordinates)) return RC(r);
        tk->type = TLBF_TASK_COORDINATES;
        snprintf(p, sizeof p, "%s.coordinates", path);
        int n = 0;
        json_t *c = json_object_get(t, "coordinates");
        if (!c) return FAIL(r, path, "%s missing", p);
        if (string_array(r, c, p, &tk->coordinates, &n)) return RC(r);
        tk->rows = n;
        if (n < 1 || n > TLBF_TASK_MAX_COORDS)
            return FAIL(r, p, "%s: %d coordinates (1..%d allowed)", p, n, TLBF_TASK_MAX_COORDS);
        return 0;
    }
    if (strcmp(ty, "station") && strcmp(ty, "orientation"))
        return FAIL(r, p, "%s '%s' unknown (\"coordinates\", \"station\" or \"orientation\")", p,
                    ty);
    if (check_keys(r, t, path, task_keys_body)) return RC(r);
    tk->type = !strcmp(ty, "station") ? TLBF_TASK_STATION : TLBF_TASK_ORIENTATION;
    tk->rows = 3;
    const char *body = NULL;
    if (opt_string(r, t, "body", path, &body)) return RC(r);
    if (!body) return FAIL(r, path, "%s.body missing (a body name)", path);
    if (!(tk->body = tlbf_strdup(body))) return NOMEM(r);
    json_t *pt = json_object_get(t, "point");
    snprintf(p, sizeof p, "%s.point", path);
    return pt ? vec(r, pt, p, 3, TLBF_SCENARIO_MAX_LENGTH, tk->point) : 0;
}

static int read_trajectory(reader *r, json_t *tr, const char *path, tlbf_scenario_task *tk)
{
    char p[160];
    snprintf(p, sizeof p, "%s.trajectory", path);
    tk->trajectory = TLBF_TRAJ_STEP;
    if (!tr) return 0;
    static const char *const keys[] = {"type", "duration", NULL};
    if (json_is_object(tr) && check_keys(r, tr, p, keys)) return RC(r);
    json_t *type = json_is_object(tr) ? json_object_get(tr, "type") : tr;
    const char *tt = json_is_string(type) ? json_string_value(type) : NULL;
    if (!tt)
        return FAIL(r, p, "%s must be \"step\" or {\"type\": \"min_jerk\", \"duration\": T}", p);
    if (!strcmp(tt, "step")) return 0;
    if (strcmp(tt, "min_jerk"))
        return FAIL(r, p, "%s type '%s' unknown (\"step\" or \"min_jerk\")", p, tt);
    tk->trajectory = TLBF_TRAJ_MIN_JERK;
    tk->trajectory_duration = 0;
    if (json_is_object(tr) &&
        opt_in_range(r, tr, "duration", p, 1e-6, TLBF_MAX_DURATION, 0, "s",
                     &tk->trajectory_duration))
        return RC(r);
    if (!(tk->trajectory_duration > 0)) return FAIL(r, p, "%s.duration must be > 0 s", p);
    return 0;
}

static int read_task(reader *r, json_t *t, int ti, tlbf_scenario_task *tk)
{
    char path[64], p[160];
    snprintf(path, sizeof path, "tasks[%d]", ti);
    if (!json_is_object(t)) return FAIL(r, path, "%s must be an object", path);
    const char *name = NULL;
    if (opt_string(r, t, "name", path, &name)) return RC(r);
    char defname[32];
    snprintf(defname, sizeof defname, "task%d", ti);
    if (!(tk->name = tlbf_strdup(name ? name : defname))) return NOMEM(r);
    if (read_task_target(r, t, path, tk)) return RC(r);
    json_t *goal = json_object_get(t, "goal"), *off = json_object_get(t, "goal_offset");
    if ((goal != NULL) == (off != NULL))
        return FAIL(r, path, "%s needs exactly one of \"goal\" and \"goal_offset\"", path);
    tk->goal_is_offset = off != NULL;
    snprintf(p, sizeof p, "%s.%s", path, off ? "goal_offset" : "goal");
    /* coordinate goals are checked against their ranges once the model is read */
    double bound = tk->type == TLBF_TASK_STATION ? TLBF_SCENARIO_MAX_LENGTH : 1e6;
    if (vec(r, off ? off : goal, p, tk->rows, bound, tk->goal)) return RC(r);
    snprintf(p, sizeof p, "%s.kp", path);
    if (gains(r, json_object_get(t, "kp"), p, tk->rows, tk->kp, 100.0, TLBF_SCENARIO_MAX_KP,
              "1/s^2"))
        return RC(r);
    snprintf(p, sizeof p, "%s.kv", path);
    if (gains(r, json_object_get(t, "kv"), p, tk->rows, tk->kv, 20.0, TLBF_SCENARIO_MAX_KV, "1/s"))
        return RC(r);
    return read_trajectory(r, json_object_get(t, "trajectory"), path, tk);
}

/* ---------------------------------------------------------------- sections */

/* Name, description, model (resolved against base_dir), variants. */
static int parse_header(reader *r, json_t *root, const char *base_dir, tlbf_scenario *sc)
{
    const char *name = NULL, *alias = NULL, *desc = NULL, *m = NULL, *variant = NULL;
    if (opt_string(r, root, "scenario", "", &name) || opt_string(r, root, "name", "", &alias) ||
        opt_string(r, root, "description", "", &desc) || opt_string(r, root, "model", "", &m) ||
        opt_string(r, root, "variant", "", &variant))
        return RC(r);
    sc->name = tlbf_strdup(name ? name : alias ? alias : "scenario");
    sc->description = tlbf_strdup(desc ? desc : "");
    if (!sc->name || !sc->description) return NOMEM(r);
    if (!m) return FAIL(r, NULL, "\"model\" missing (path of the model file)");
    if (m[0] == '/' || !base_dir || !base_dir[0]) {
        sc->model = tlbf_strdup(m);
    } else {
        size_t n = strlen(base_dir) + strlen(m) + 2;
        if ((sc->model = malloc(n))) snprintf(sc->model, n, "%s/%s", base_dir, m);
    }
    if (!sc->model) return NOMEM(r);
    json_t *v = json_object_get(root, "variants");
    if (v) {
        if (variant) return FAIL(r, "variant", "give \"variants\" or \"variant\", not both");
        if (string_array(r, v, "variants", &sc->variants, &sc->n_variants)) return RC(r);
        if (sc->n_variants < 1) return FAIL(r, "variants", "\"variants\" is empty");
    } else {
        sc->n_variants = 1;
        if (!(sc->variants = calloc(1, sizeof(char *)))) return NOMEM(r);
        if (variant && !(sc->variants[0] = tlbf_strdup(variant))) return NOMEM(r);
    }
    for (int i = 0; i < sc->n_variants; ++i) {
        char p[64], what[80];
        snprintf(p, sizeof p, v ? "variants[%d]" : "variant", i);
        snprintf(what, sizeof what, "%s", p);
        if (sc->variants[i] && tlbf_output_name_check(sc->variants[i], what, r->err))
            return fail_code(r, r->err->code, p, "%s", r->err->message);
    }
    return 0;
}

static int parse_passive(reader *r, json_t *v, tlbf_scenario *sc)
{
    if (!v) return 0;
    if (json_is_array(v)) return string_array(r, v, "passive", &sc->passive, &sc->n_passive);
    if (!json_is_object(v))
        return FAIL(r, "passive",
                    "\"passive\" must be an array of coordinate names or an object "
                    "{\"variant\": [names]}");
    int n = (int)json_object_size(v);
    sc->passive_variant_name = calloc((size_t)n + 1, sizeof(char *));
    sc->passive_variant_count = calloc((size_t)n + 1, sizeof(int));
    sc->passive_variant = calloc((size_t)n + 1, sizeof(char **));
    if (!sc->passive_variant_name || !sc->passive_variant_count || !sc->passive_variant)
        return NOMEM(r);
    const char *key;
    json_t *val;
    json_object_foreach(v, key, val)
    {
        int i = sc->n_passive_variant;
        char p[160];
        join_path(p, sizeof p, "passive", key);
        if (!(sc->passive_variant_name[i] = tlbf_strdup(key))) return NOMEM(r);
        sc->n_passive_variant = i + 1;
        if (string_array(r, val, p, &sc->passive_variant[i], &sc->passive_variant_count[i]))
            return RC(r);
    }
    return 0;
}

static int parse_initial(reader *r, json_t *init, tlbf_scenario *sc)
{
    static const char *const keys[] = {"q", "u", NULL};
    if (!init) return 0;
    if (object_or_absent(r, init, "initial") || check_keys(r, init, "initial", keys)) return RC(r);
    /* coordinate values are checked against their ranges once the model is read */
    if (name_values(r, json_object_get(init, "q"), "initial.q", 1e6, "", &sc->initial_q,
                    &sc->n_initial_q))
        return RC(r);
    return name_values(r, json_object_get(init, "u"), "initial.u", TLBF_SCENARIO_MAX_SPEED,
                       "rad/s or m/s", &sc->initial_u, &sc->n_initial_u);
}

static int parse_integrator_control(reader *r, json_t *root, tlbf_scenario *sc)
{
    static const char *const in_keys[] = {"accuracy", "constraint_tolerance", "max_step", NULL};
    static const char *const ctl_keys[] = {"rate", NULL};
    json_t *in = json_object_get(root, "integrator"), *ctl = json_object_get(root, "control");
    sc->integrator.accuracy = 1e-8;
    if (object_or_absent(r, in, "integrator") || object_or_absent(r, ctl, "control")) return RC(r);
    if (in &&
        (check_keys(r, in, "integrator", in_keys) ||
         opt_in_range(r, in, "accuracy", "integrator", TLBF_SCENARIO_MIN_ACCURACY, 0.5, 0, "",
                      &sc->integrator.accuracy) ||
         opt_in_range(r, in, "constraint_tolerance", "integrator", TLBF_SCENARIO_MIN_ACCURACY, 0.5,
                      1, "", &sc->integrator.constraint_tolerance) ||
         opt_in_range(r, in, "max_step", "integrator", TLBF_SCENARIO_MIN_MAX_STEP,
                      TLBF_MAX_DURATION, 1, "s", &sc->integrator.max_step)))
        return RC(r);
    if (ctl &&
        (check_keys(r, ctl, "control", ctl_keys) ||
         opt_in_range(r, ctl, "rate", "control", 1e-6, TLBF_SCENARIO_MAX_RATE, 1,
                      "Hz (0: every dynamics evaluation)", &sc->control_rate)))
        return RC(r);
    return 0;
}

static int parse_output_limits(reader *r, json_t *root, tlbf_scenario *sc)
{
    static const char *const out_keys[] = {"interval", "plots", NULL};
    static const char *const dv_keys[] = {"max_task_error", "max_constraint_error", NULL};
    static const char *const lim_keys[] = {"max_steps", "max_rows", "max_wall_seconds", NULL};
    json_t *out = json_object_get(root, "output"), *dv = json_object_get(root, "divergence");
    json_t *lim = json_object_get(root, "limits");
    sc->output_interval = 0.01;
    sc->plots = 1;
    if (object_or_absent(r, out, "output") || object_or_absent(r, dv, "divergence") ||
        object_or_absent(r, lim, "limits"))
        return RC(r);
    if (out) {
        if (check_keys(r, out, "output", out_keys) ||
            opt_in_range(r, out, "interval", "output", TLBF_SCENARIO_MIN_INTERVAL,
                         TLBF_MAX_DURATION, 0, "s", &sc->output_interval))
            return RC(r);
        json_t *pl = json_object_get(out, "plots");
        if (pl && !json_is_boolean(pl))
            return FAIL(r, "output.plots", "output.plots must be true or false");
        if (pl) sc->plots = json_is_true(pl);
    }
    if (dv &&
        (check_keys(r, dv, "divergence", dv_keys) ||
         opt_in_range(r, dv, "max_task_error", "divergence", 0, 1e6, 0, "", &sc->max_task_error) ||
         opt_in_range(r, dv, "max_constraint_error", "divergence", 0, 1e6, 0, "",
                      &sc->max_constraint_error)))
        return RC(r);
    double steps = 0, rows = 0;
    if (lim &&
        (check_keys(r, lim, "limits", lim_keys) ||
         opt_in_range(r, lim, "max_steps", "limits", 1, 1e15, 0, "steps", &steps) ||
         opt_in_range(r, lim, "max_rows", "limits", 1, 1e12, 0, "rows", &rows) ||
         opt_in_range(r, lim, "max_wall_seconds", "limits", 1e-3, 1e9, 0, "s",
                      &sc->limits.max_wall_seconds)))
        return RC(r);
    sc->limits.max_steps = (long)steps;
    sc->limits.max_rows = (long)rows;
    return 0;
}

static int parse_figure(reader *r, json_t *fig, tlbf_scenario *sc)
{
    static const char *const keys[] = {"name", "title", "task_label", "torques", "task_rows", NULL};
    if (!fig) return 0;
    if (object_or_absent(r, fig, "figure") || check_keys(r, fig, "figure", keys)) return RC(r);
    const char *name, *title, *label;
    if (opt_string(r, fig, "name", "figure", &name) ||
        opt_string(r, fig, "title", "figure", &title) ||
        opt_string(r, fig, "task_label", "figure", &label))
        return RC(r);
    sc->figure_name = tlbf_strdup(name ? name : sc->name);
    sc->figure_title = tlbf_strdup(title ? title : sc->name);
    sc->figure_task_label = tlbf_strdup(label ? label : "angle (rad)");
    if (!sc->figure_name || !sc->figure_title || !sc->figure_task_label) return NOMEM(r);
    const char *where = name ? "figure.name" : "scenario";
    if (tlbf_output_name_check(sc->figure_name,
                               name ? "figure.name"
                                    : "the scenario name (the figure's "
                                      "default name)",
                               r->err))
        return fail_code(r, r->err->code, where, "%s", r->err->message);
    json_t *v = json_object_get(fig, "torques");
    if (v && string_array(r, v, "figure.torques", &sc->figure_torques, &sc->n_figure_torques))
        return RC(r);
    v = json_object_get(fig, "task_rows");
    if (v && string_array(r, v, "figure.task_rows", &sc->figure_rows, &sc->n_figure_rows))
        return RC(r);
    return 0;
}

/* "torques" / "reserves" of the actuation: {"coordinates": [...],
 * "optimal_force": F}. */
static int parse_actuators(reader *r, json_t *v, const char *path, char ***names, int *count,
                           double *force)
{
    static const char *const keys[] = {"coordinates", "optimal_force", NULL};
    if (!v) return 0;
    char p[64];
    if (object_or_absent(r, v, path) || check_keys(r, v, path, keys)) return RC(r);
    snprintf(p, sizeof p, "%s.coordinates", path);
    json_t *c = json_object_get(v, "coordinates");
    if (!c) return FAIL(r, path, "%s needs \"coordinates\" (an array of coordinate names)", path);
    if (string_array(r, c, p, names, count)) return RC(r);
    return opt_in_range(r, v, "optimal_force", path, 1e-6, TLBF_SCENARIO_MAX_FORCE, 0, "N m or N",
                        force);
}

/* "actuation": "torques" (the default), "muscles", or {"type": "muscles",
 * "solver", "physiology", "activation_time_constant", "torques",
 * "reserves"} (docs/control.md, "Muscle actuation"). */
static int parse_actuation(reader *r, json_t *v, tlbf_scenario *sc)
{
    static const char *const keys[] = {
        "type", "solver", "physiology", "activation_time_constant", "torques", "reserves", NULL};
    sc->muscle_solver = TLBF_QP_SPHERE;
    sc->muscle_physiology = 1;
    sc->torque_optimal_force = 100;
    sc->reserve_optimal_force = 10;
    if (!v) return 0;
    json_t *type = json_is_object(v) ? json_object_get(v, "type") : v;
    const char *tp = json_is_object(v) ? "actuation.type" : "actuation";
    if (json_is_object(v) && check_keys(r, v, "actuation", keys)) return RC(r);
    if (!json_is_string(type) ||
        (strcmp(json_string_value(type), "torques") && strcmp(json_string_value(type), "muscles")))
        return FAIL(r, type ? tp : "actuation",
                    "%s must be \"torques\" (ideal joint torques) or \"muscles\" (the model's "
                    "muscles)",
                    tp);
    sc->muscles = !strcmp(json_string_value(type), "muscles");
    if (!json_is_object(v)) return 0;
    if (!sc->muscles && json_object_size(v) > 1)
        return FAIL(r, "actuation",
                    "actuation options other than \"type\" need \"type\": "
                    "\"muscles\"");
    const char *solver;
    if (opt_string(r, v, "solver", "actuation", &solver)) return RC(r);
    if (solver && tlbf_qp_solver_from_name(solver, &sc->muscle_solver, r->err))
        return fail_code(r, TLBF_EINVAL, "actuation.solver", "actuation.solver: %s",
                         r->err->message);
    json_t *ph = json_object_get(v, "physiology");
    if (ph && !json_is_boolean(ph))
        return FAIL(r, "actuation.physiology", "actuation.physiology must be true or false");
    if (ph) sc->muscle_physiology = json_is_true(ph);
    if (opt_in_range(r, v, "activation_time_constant", "actuation", 1e-4, 10, 1, "s",
                     &sc->activation_time_constant))
        return RC(r);
    if (parse_actuators(r, json_object_get(v, "torques"), "actuation.torques",
                        &sc->torque_actuators, &sc->n_torque_actuators,
                        &sc->torque_optimal_force) ||
        parse_actuators(r, json_object_get(v, "reserves"), "actuation.reserves", &sc->reserves,
                        &sc->n_reserves, &sc->reserve_optimal_force))
        return RC(r);
    return 0;
}

static int parse(reader *r, json_t *root, const char *base_dir, tlbf_scenario *sc)
{
    static const char *const keys[] = {
        "scenario",   "name",     "description", "model",     "variants",
        "variant",    "passive",  "initial",     "tasks",     "constraint_force",
        "posture",    "duration", "integrator",  "control",   "output",
        "divergence", "figure",   "limits",      "actuation", NULL};
    static const char *const posture_keys[] = {"kp", "kv", NULL};
    if (!json_is_object(root)) return FAIL(r, NULL, "a scenario must be a JSON object");
    if (check_keys(r, root, "", keys) || parse_header(r, root, base_dir, sc) ||
        parse_passive(r, json_object_get(root, "passive"), sc) ||
        parse_initial(r, json_object_get(root, "initial"), sc))
        return RC(r);
    json_t *tasks = json_object_get(root, "tasks");
    if (!json_is_array(tasks) || json_array_size(tasks) == 0)
        return FAIL(r, tasks ? "tasks" : NULL,
                    "\"tasks\" missing or empty (an array of task objects)");
    sc->n_tasks = (int)json_array_size(tasks);
    if (!(sc->tasks = calloc((size_t)sc->n_tasks, sizeof *sc->tasks))) return NOMEM(r);
    for (int i = 0; i < sc->n_tasks; ++i)
        if (read_task(r, json_array_get(tasks, (size_t)i), i, &sc->tasks[i])) return RC(r);
    if (name_values(r, json_object_get(root, "constraint_force"), "constraint_force",
                    TLBF_SCENARIO_MAX_FORCE, "N or N m", &sc->constraint_force,
                    &sc->n_constraint_force))
        return RC(r);
    json_t *post = json_object_get(root, "posture");
    if (object_or_absent(r, post, "posture")) return RC(r);
    if (post &&
        (check_keys(r, post, "posture", posture_keys) ||
         opt_in_range(r, post, "kp", "posture", 0, TLBF_SCENARIO_MAX_KP, 0, "1/s^2",
                      &sc->posture_kp) ||
         opt_in_range(r, post, "kv", "posture", 0, TLBF_SCENARIO_MAX_KV, 0, "1/s",
                      &sc->posture_kv)))
        return RC(r);
    sc->duration = 1.0;
    if (opt_in_range(r, root, "duration", "", 1e-6, TLBF_MAX_DURATION, 0, "s", &sc->duration) ||
        parse_integrator_control(r, root, sc) || parse_output_limits(r, root, sc) ||
        parse_figure(r, json_object_get(root, "figure"), sc) ||
        parse_actuation(r, json_object_get(root, "actuation"), sc))
        return RC(r);
    return 0;
}

int tlbf_scenario_read_string(const char *text, const char *source_name, const char *base_dir,
                              tlbf_scenario *sc, tlbf_error *err)
{
    memset(sc, 0, sizeof *sc);
    const char *src = source_name ? source_name : "<scenario>";
    json_error_t je;
    /* a key given twice would silently keep one of the two values */
    json_t *root = json_loads(text, JSON_REJECT_DUPLICATES, &je);
    if (!root)
        return tlbf_error_set(err, TLBF_EPARSE, "%s:%d:%d: %s", src, je.line, je.column, je.text);
    tlbf_error local = {0};
    reader r = {src, text, err ? err : &local};
    sc->source = tlbf_strdup(src);
    int rc = sc->source ? parse(&r, root, base_dir, sc) : NOMEM(&r);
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
    if (!text) {
        fclose(f);
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    }
    size_t got = fread(text, 1, (size_t)(len > 0 ? len : 0), f);
    fclose(f);
    text[got] = 0;
    char *dir = tlbf_strdup(path);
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
