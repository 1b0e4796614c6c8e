/* model_json_read.c - the native model format's reader (docs/model-format.md):
 * typed values with messages that name the element ("model.json: joints[2]
 * 'elbow': unknown joint type 'hinge'"), functions, and the element arrays
 * of one model object. JSON through jansson; the schema walk is
 * hand-written because jansson has no schema validator. */
#include "model_json_common.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ================================================================ reader */

int mj_rfail(rd *r, int code, const char *fmt, ...)
{
    char msg[TLBF_ERROR_MESSAGE_SIZE];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return tlbf_error_set(r->err, code, "%.300s: %.150s%.560s", r->source, r->prefix, msg);
}

static const char *kind_of(const json_t *v)
{
    switch (json_typeof(v)) {
    case JSON_OBJECT: return "an object";
    case JSON_ARRAY: return "an array";
    case JSON_STRING: return "a string";
    case JSON_INTEGER:
    case JSON_REAL: return "a number";
    case JSON_TRUE:
    case JSON_FALSE: return "a boolean";
    case JSON_NULL: return "null";
    }
    return "?";
}

/* Describe a wrong value: strings are quoted (so "nan" shows as such). */
void mj_describe(const json_t *v, char *buf, size_t size)
{
    if (json_is_string(v))
        snprintf(buf, size, "the string \"%.40s\"", json_string_value(v));
    else
        snprintf(buf, size, "%s", kind_of(v));
}

/* Unknown keys are errors (they are typos); keys starting with '_' are comments. */
int mj_check_keys(rd *r, const json_t *obj, const char *const *allowed, const char *path)
{
    const char *key;
    json_t *v;
    json_object_foreach((json_t *)obj, key, v)
    {
        (void)v;
        if (key[0] == '_') continue;
        int ok = 0;
        for (const char *const *a = allowed; *a && !ok; ++a)
            ok = strcmp(*a, key) == 0;
        if (!ok) {
            char list[400] = "";
            size_t len = 0;
            for (const char *const *a = allowed; *a; ++a) {
                int w = snprintf(list + len, sizeof list - len, "%s%s", len ? ", " : "", *a);
                if (w < 0 || (size_t)w >= sizeof list - len) break;
                len += (size_t)w;
            }
            return mj_rfail(r, TLBF_EINVAL, "%s: unknown key '%s' (allowed: %s)", path, key, list);
        }
    }
    return TLBF_OK;
}

int mj_need_object(rd *r, const json_t *v, const char *path)
{
    if (!json_is_object(v)) {
        char got[80];
        mj_describe(v, got, sizeof got);
        return mj_rfail(r, TLBF_EINVAL, "%s must be an object, not %s", path, got);
    }
    return TLBF_OK;
}

static int as_number(rd *r, const json_t *v, double *out, const char *path, const char *key)
{
    *out = 0.0;
    if (!json_is_number(v)) {
        char got[80];
        mj_describe(v, got, sizeof got);
        return mj_rfail(r, TLBF_ENUMERIC, "%s: '%s' must be a finite number, not %s%s", path, key,
                        got, json_is_string(v) ? " (JSON has no NaN or infinity)" : "");
    }
    *out = json_number_value(v);
    if (!isfinite(*out)) return mj_rfail(r, TLBF_ENUMERIC, "%s: '%s' is not finite", path, key);
    return TLBF_OK;
}

/* obj[key] as a number; absent -> def (or an error when required). */
static int get_num(rd *r, const json_t *obj, const char *key, double *out, int required, double def,
                   const char *path)
{
    *out = def;
    const json_t *v = json_object_get(obj, key);
    if (!v) {
        if (required) return mj_rfail(r, TLBF_EINVAL, "%s: missing '%s'", path, key);
        *out = def;
        return TLBF_OK;
    }
    return as_number(r, v, out, path, key);
}

/* obj[key] as exactly n numbers; absent -> zeros/def (or an error). */
int mj_get_vec(rd *r, const json_t *obj, const char *key, double *out, size_t n, int required,
               const double *def, const char *path)
{
    const json_t *v = json_object_get(obj, key);
    if (!v) {
        if (required) return mj_rfail(r, TLBF_EINVAL, "%s: missing '%s'", path, key);
        for (size_t i = 0; i < n; ++i)
            out[i] = def ? def[i] : 0.0;
        return TLBF_OK;
    }
    if (!json_is_array(v) || json_array_size(v) != n) {
        char got[80];
        mj_describe(v, got, sizeof got);
        if (json_is_array(v)) snprintf(got, sizeof got, "an array of %zu", json_array_size(v));
        return mj_rfail(r, TLBF_EINVAL, "%s: '%s' must be an array of %zu numbers, not %s", path,
                        key, n, got);
    }
    for (size_t i = 0; i < n; ++i) {
        char k[64];
        snprintf(k, sizeof k, "%s[%zu]", key, i);
        int rc = as_number(r, json_array_get(v, i), &out[i], path, k);
        if (rc) return rc;
    }
    return TLBF_OK;
}

/* obj[key] as an array of numbers of any length >= min_n (malloc'd). */
static int get_list(rd *r, const json_t *obj, const char *key, double **out, int *n, int min_n,
                    const char *path)
{
    const json_t *v = json_object_get(obj, key);
    *out = NULL;
    *n = 0;
    if (!v) return mj_rfail(r, TLBF_EINVAL, "%s: missing '%s'", path, key);
    if (!json_is_array(v)) {
        char got[80];
        mj_describe(v, got, sizeof got);
        return mj_rfail(r, TLBF_EINVAL, "%s: '%s' must be an array of numbers, not %s", path, key,
                        got);
    }
    const size_t m = json_array_size(v);
    if ((int)m < min_n)
        return mj_rfail(r, TLBF_EINVAL, "%s: '%s' needs at least %d number%s", path, key, min_n,
                        min_n == 1 ? "" : "s");
    double *p = malloc((m ? m : 1) * sizeof *p);
    if (!p) return mj_rfail(r, TLBF_ENOMEM, "out of memory");
    for (size_t i = 0; i < m; ++i) {
        char k[64];
        snprintf(k, sizeof k, "%s[%zu]", key, i);
        int rc = as_number(r, json_array_get(v, i), &p[i], path, k);
        if (rc) {
            free(p);
            return rc;
        }
    }
    *out = p;
    *n = (int)m;
    return TLBF_OK;
}

int mj_get_str(rd *r, const json_t *obj, const char *key, const char **out, int required,
               const char *def, const char *path)
{
    *out = def ? def : "";
    const json_t *v = json_object_get(obj, key);
    if (!v) {
        if (required) return mj_rfail(r, TLBF_EINVAL, "%s: missing '%s'", path, key);
        *out = def;
        return TLBF_OK;
    }
    if (!json_is_string(v)) {
        char got[80];
        mj_describe(v, got, sizeof got);
        return mj_rfail(r, TLBF_EINVAL, "%s: '%s' must be a string, not %s", path, key, got);
    }
    *out = json_string_value(v);
    return TLBF_OK;
}

static int get_bool(rd *r, const json_t *obj, const char *key, int *out, int def, const char *path)
{
    *out = def;
    const json_t *v = json_object_get(obj, key);
    if (!v) {
        *out = def;
        return TLBF_OK;
    }
    if (!json_is_boolean(v)) {
        char got[80];
        mj_describe(v, got, sizeof got);
        return mj_rfail(r, TLBF_EINVAL, "%s: '%s' must be true or false, not %s", path, key, got);
    }
    *out = json_is_true(v);
    return TLBF_OK;
}

/* An array member (absent = empty); each entry must be an object. */
static int get_array(rd *r, const json_t *obj, const char *key, const json_t **out,
                     const char *path)
{
    const json_t *v = json_object_get(obj, key);
    *out = v;
    if (v && !json_is_array(v)) {
        char got[80];
        mj_describe(v, got, sizeof got);
        return mj_rfail(r, TLBF_EINVAL, "%s'%s' must be an array, not %s", path, key, got);
    }
    return TLBF_OK;
}

static int get_frame(rd *r, const json_t *obj, const char *key, tlbf_frame_desc *f,
                     const char *path)
{
    const json_t *v = json_object_get(obj, key);
    memset(f, 0, sizeof *f);
    if (!v) return TLBF_OK;
    char p[300];
    snprintf(p, sizeof p, "%s: %s", path, key);
    static const char *const keys[] = {"translation", "rotation_xyz", NULL};
    int rc;
    if ((rc = mj_need_object(r, v, p)) || (rc = mj_check_keys(r, v, keys, p)) ||
        (rc = mj_get_vec(r, v, "translation", f->translation, 3, 0, NULL, p)) ||
        (rc = mj_get_vec(r, v, "rotation_xyz", f->rotation_xyz, 3, 0, NULL, p)))
        return rc;
    return TLBF_OK;
}

/* Resolve a name of some kind; -1 with an error when absent. */
static int ref_body(rd *r, const json_t *obj, const char *key, int *out, const char *path)
{
    const char *s = NULL;
    int rc = mj_get_str(r, obj, key, &s, 1, NULL, path);
    if (rc) return rc;
    *out = tlbf_model_find_body(r->d, s);
    if (*out < 0)
        return mj_rfail(r, TLBF_EINVAL, "%s: %s '%s' is not a body of the model", path, key, s);
    return TLBF_OK;
}

static int ref_coord_value(rd *r, const json_t *v, int *out, const char *path, const char *what)
{
    if (!json_is_string(v)) {
        char got[80];
        mj_describe(v, got, sizeof got);
        return mj_rfail(r, TLBF_EINVAL, "%s: %s must be a coordinate name, not %s", path, what,
                        got);
    }
    *out = tlbf_model_find_coordinate(r->d, json_string_value(v));
    if (*out < 0)
        return mj_rfail(r, TLBF_EINVAL, "%s: %s '%s' is not a coordinate of the model", path, what,
                        json_string_value(v));
    return TLBF_OK;
}

/* An array of coordinate names (at most 6). */
static int ref_coords(rd *r, const json_t *obj, const char *key, int *out, int *n, int required,
                      const char *path)
{
    const json_t *v = json_object_get(obj, key);
    *n = 0;
    if (!v) {
        if (required) return mj_rfail(r, TLBF_EINVAL, "%s: missing '%s'", path, key);
        return TLBF_OK;
    }
    if (!json_is_array(v) || json_array_size(v) > 6)
        return mj_rfail(r, TLBF_EINVAL, "%s: '%s' must be an array of at most 6 coordinate names",
                        path, key);
    for (size_t i = 0; i < json_array_size(v); ++i) {
        char what[64];
        snprintf(what, sizeof what, "%s[%zu]", key, i);
        int rc = ref_coord_value(r, json_array_get(v, i), &out[i], path, what);
        if (rc) return rc;
    }
    *n = (int)json_array_size(v);
    return TLBF_OK;
}

/* ------------------------------------------------------------ functions */

static const struct {
    const char *name;
    tlbf_function_type type;
} fn_types[] = {
    {"constant", TLBF_FN_CONSTANT},
    {"linear", TLBF_FN_LINEAR},
    {"natural_cubic_spline", TLBF_FN_NATURAL_CUBIC_SPLINE},
    {"simm_spline", TLBF_FN_SIMM_SPLINE},
    {"piecewise_linear", TLBF_FN_PIECEWISE_LINEAR},
    {"polynomial", TLBF_FN_POLYNOMIAL},
};

const char *mj_fn_type_name(tlbf_function_type t)
{
    for (size_t i = 0; i < sizeof fn_types / sizeof *fn_types; ++i)
        if (fn_types[i].type == t) return fn_types[i].name;
    return NULL;
}

/* A function taking `n_args` arguments (the coordinates of its context). */
static int read_function(rd *r, const json_t *v, int n_args, tlbf_function *f, const char *where)
{
    char path[400];
    snprintf(path, sizeof path, "%s: function", where);
    memset(f, 0, sizeof *f);
    int rc = mj_need_object(r, v, path);
    if (rc) return rc;
    const char *tname;
    if ((rc = mj_get_str(r, v, "type", &tname, 1, NULL, path))) return rc;
    int found = -1;
    for (size_t i = 0; i < sizeof fn_types / sizeof *fn_types; ++i)
        if (strcmp(fn_types[i].name, tname) == 0) found = (int)i;
    if (found < 0)
        return mj_rfail(r, TLBF_EINVAL,
                        "%s: unknown function type '%s' (constant, linear, natural_cubic_spline, "
                        "simm_spline, piecewise_linear, polynomial)",
                        path, tname);
    f->type = fn_types[found].type;
    if ((rc = get_num(r, v, "scale", &f->scale, 0, 1.0, path))) return rc;
    double nargs_d;
    switch (f->type) {
    case TLBF_FN_CONSTANT: {
        static const char *const keys[] = {"type", "value", "scale", "n_args", NULL};
        if ((rc = mj_check_keys(r, v, keys, path))) return rc;
        double value;
        if ((rc = get_num(r, v, "value", &value, 1, 0, path)) ||
            (rc = get_num(r, v, "n_args", &nargs_d, 0, n_args, path)))
            return rc;
        if (nargs_d != floor(nargs_d) || nargs_d < 0 || nargs_d > 6)
            return mj_rfail(r, TLBF_EINVAL, "%s: 'n_args' must be an integer 0..6", path);
        f->n_args = (int)nargs_d;
        f->n = 1;
        f->c = malloc(sizeof *f->c);
        if (!f->c) return mj_rfail(r, TLBF_ENOMEM, "out of memory");
        f->c[0] = value;
        break;
    }
    case TLBF_FN_LINEAR:
    case TLBF_FN_POLYNOMIAL: {
        static const char *const keys[] = {"type", "coefficients", "scale", NULL};
        if ((rc = mj_check_keys(r, v, keys, path)) ||
            (rc = get_list(r, v, "coefficients", &f->c, &f->n, 1, path)))
            return rc;
        f->n_args = f->type == TLBF_FN_LINEAR ? f->n - 1 : 1;
        if (f->type == TLBF_FN_LINEAR && f->n_args != n_args)
            return mj_rfail(r, TLBF_EINVAL,
                            "%s: a linear function of %d coordinate%s needs %d coefficients "
                            "(one slope per coordinate, then the intercept), not %d",
                            path, n_args, n_args == 1 ? "" : "s", n_args + 1, f->n);
        break;
    }
    default: {
        static const char *const keys[] = {"type", "x", "y", "scale", NULL};
        int ny;
        if ((rc = mj_check_keys(r, v, keys, path)) ||
            (rc = get_list(r, v, "x", &f->x, &f->n, 1, path)) ||
            (rc = get_list(r, v, "y", &f->y, &ny, 1, path)))
            return rc;
        if (ny != f->n)
            return mj_rfail(r, TLBF_EINVAL, "%s: 'x' has %d values but 'y' has %d", path, f->n, ny);
        f->n_args = 1;
        break;
    }
    }
    if (f->type != TLBF_FN_CONSTANT && f->n_args != n_args)
        return mj_rfail(r, TLBF_EINVAL,
                        "%s: a %s function takes %d argument%s, but %d coordinate%s given", path,
                        tname, f->n_args, f->n_args == 1 ? "" : "s", n_args,
                        n_args == 1 ? " is" : "s are");
    tlbf_error e;
    tlbf_error_clear(&e);
    if ((rc = tlbf_function_prepare(f, &e))) return mj_rfail(r, rc, "%s: %s", path, e.message);
    return TLBF_OK;
}

/* "function" member; absent: identity for one argument, constant 0 for none. */
static int read_function_member(rd *r, const json_t *obj, int n_args, tlbf_function *f,
                                const char *where)
{
    const json_t *v = json_object_get(obj, "function");
    if (v) return read_function(r, v, n_args, f, where);
    tlbf_error e;
    int rc;
    if (n_args == 0)
        rc = tlbf_function_make_constant(f, 0.0, &e);
    else if (n_args == 1) {
        const double one = 1.0;
        rc = tlbf_function_make_linear(f, 1, &one, 0.0, &e);
    } else
        return mj_rfail(r, TLBF_EINVAL, "%s: missing 'function' (needed for %d coordinates)", where,
                        n_args);
    return rc ? mj_rfail(r, rc, "%s: %s", where, e.message) : TLBF_OK;
}

/* ------------------------------------------------------------- elements */

/* Index of s among the n names of a kind (joint types, ...), or -1. */
static int name_index(const char *s, const char *const *names, int n)
{
    for (int k = 0; k < n; ++k)
        if (strcmp(s, names[k]) == 0) return k;
    return -1;
}

/* Reads the rest of one element of a top-level array: `v` is an object whose
 * keys are checked, `name` its naming member, `path` "<array>[i] '<name>'". */
typedef int (*element_reader)(rd *r, const json_t *v, const char *name, const char *path);

/* Each element of `arr` (NULL: none) in order: it must be an object with the
 * string member `name_key`; it is then named in messages by that value, its
 * keys are checked against `keys`, and `read` takes the rest. */
static int for_each_element(rd *r, const json_t *arr, const char *array_key, const char *name_key,
                            const char *const *keys, element_reader read)
{
    size_t i;
    const json_t *v;
    json_array_foreach(arr, i, v)
    {
        char path[300];
        snprintf(path, sizeof path, "%s[%zu]", array_key, i);
        const char *name;
        int rc;
        if ((rc = mj_need_object(r, v, path)) ||
            (rc = mj_get_str(r, v, name_key, &name, 1, NULL, path)))
            return rc;
        snprintf(path, sizeof path, "%s[%zu] '%.200s'", array_key, i, name);
        if ((rc = mj_check_keys(r, v, keys, path)) || (rc = read(r, v, name, path))) return rc;
    }
    return TLBF_OK;
}

/* The array root[array_key] (absent = empty), element by element as above. */
static int read_elements(rd *r, const json_t *root, const char *array_key, const char *name_key,
                         const char *const *keys, element_reader read)
{
    const json_t *arr;
    int rc = get_array(r, root, array_key, &arr, "");
    return rc ? rc : for_each_element(r, arr, array_key, name_key, keys, read);
}

static int read_body(rd *r, const json_t *v, const char *name, const char *path)
{
    int rc;
    if (tlbf_model_find_body(r->d, name) >= 0)
        return mj_rfail(r, TLBF_EINVAL, "%s: a body named '%s' exists already%s", path, name,
                        tlbf_model_find_body(r->d, name) == 0 ? " (the ground is implicit)" : "");
    int b = tlbf_model_add_body(r->d, name, r->err);
    if (b < 0) return b;
    tlbf_body_desc *bd = &r->d->bodies[b];
    if ((rc = get_num(r, v, "mass", &bd->mass, 1, 0, path)) ||
        (rc = mj_get_vec(r, v, "mass_center", bd->mass_center, 3, 0, NULL, path)) ||
        (rc = mj_get_vec(r, v, "inertia", bd->inertia, 6, 0, NULL, path)))
        return rc;
    if (bd->mass < 0)
        return mj_rfail(r, TLBF_ENUMERIC, "%s: mass %g must be positive", path, bd->mass);
    return TLBF_OK;
}

int mj_read_bodies(rd *r, const json_t *root)
{
    static const char *const keys[] = {"name", "mass", "mass_center", "inertia", NULL};
    return read_elements(r, root, "bodies", "name", keys, read_body);
}

const char *const mj_motion_names[3] = {"rotational", "translational", "coupled"};

static int read_coordinate(rd *r, const json_t *v, const char *name, const char *path)
{
    int rc;
    const char *motion;
    const int prev = tlbf_model_find_coordinate(r->d, name);
    if (prev >= 0)
        return mj_rfail(r, TLBF_EINVAL,
                        "%s: coordinate name '%s' used twice (also coordinates[%d])", path, name,
                        prev);
    int c = tlbf_model_add_coordinate(r->d, name, -1, TLBF_MOTION_ROTATIONAL, r->err);
    if (c < 0) return c;
    tlbf_coordinate_desc *cd = &r->d->coords[c];
    if ((rc = mj_get_str(r, v, "motion", &motion, 0, NULL, path))) return rc;
    if (motion) {
        const int m = name_index(motion, mj_motion_names, 3);
        if (m < 0)
            return mj_rfail(r, TLBF_EINVAL,
                            "%s: unknown motion '%s' (rotational, translational, coupled)", path,
                            motion);
        cd->motion = (tlbf_motion_type)m;
        r->coord_has_motion[c] = 1;
    }
    r->coord_has_range[c] = json_object_get(v, "range") != NULL;
    if ((rc = mj_get_vec(r, v, "range", cd->range, 2, 0, NULL, path)) ||
        (rc = get_num(r, v, "default_value", &cd->default_value, 0, 0, path)) ||
        (rc = get_num(r, v, "default_speed", &cd->default_speed, 0, 0, path)) ||
        (rc = get_bool(r, v, "locked", &cd->locked, 0, path)) ||
        (rc = get_bool(r, v, "clamped", &cd->clamped, 0, path)))
        return rc;
    if (r->coord_has_range[c] && cd->range[0] > cd->range[1])
        return mj_rfail(r, TLBF_EINVAL, "%s: range [%g, %g] has min > max", path, cd->range[0],
                        cd->range[1]);
    return TLBF_OK;
}

int mj_read_coordinates(rd *r, const json_t *root)
{
    const json_t *arr;
    int rc = get_array(r, root, "coordinates", &arr, "");
    if (rc || !arr) return rc;
    const size_t n = json_array_size(arr);
    r->coord_has_range = calloc(n ? n : 1, 1);
    r->coord_has_motion = calloc(n ? n : 1, 1);
    if (!r->coord_has_range || !r->coord_has_motion)
        return mj_rfail(r, TLBF_ENOMEM, "out of memory");
    static const char *const keys[] = {"name",   "range",   "default_value", "default_speed",
                                       "locked", "clamped", "motion",        NULL};
    return for_each_element(r, arr, "coordinates", "name", keys, read_coordinate);
}

static int read_axes(rd *r, const json_t *v, tlbf_joint_desc *j, const char *path)
{
    const json_t *arr;
    int rc = get_array(r, v, "axes", &arr, path);
    if (rc) return rc;
    if (!arr) return mj_rfail(r, TLBF_EINVAL, "%s: a custom joint needs 'axes'", path);
    int used[6] = {0};
    int n_rot = 0, n_tr = 0;
    static const char *const keys[] = {"type", "axis", "coordinates", "function", NULL};
    size_t i;
    const json_t *a;
    json_array_foreach(arr, i, a)
    {
        char ap[400];
        snprintf(ap, sizeof ap, "%s: axes[%zu]", path, i);
        const char *type;
        if ((rc = mj_need_object(r, a, ap)) || (rc = mj_check_keys(r, a, keys, ap)) ||
            (rc = mj_get_str(r, a, "type", &type, 1, NULL, ap)))
            return rc;
        int slot;
        if (strcmp(type, "rotation") == 0) {
            if (n_rot == 3) return mj_rfail(r, TLBF_EINVAL, "%s: more than 3 rotation axes", ap);
            slot = n_rot++;
        } else if (strcmp(type, "translation") == 0) {
            if (n_tr == 3) return mj_rfail(r, TLBF_EINVAL, "%s: more than 3 translation axes", ap);
            slot = 3 + n_tr++;
        } else {
            return mj_rfail(r, TLBF_EINVAL, "%s: unknown axis type '%s' (rotation, translation)",
                            ap, type);
        }
        tlbf_axis_desc *ax = &j->axes[slot];
        used[slot] = 1;
        if ((rc = mj_get_vec(r, a, "axis", ax->axis, 3, 1, NULL, ap)) ||
            (rc = ref_coords(r, a, "coordinates", ax->coords, &ax->n_coords, 0, ap)) ||
            (rc = read_function_member(r, a, ax->n_coords, &ax->function, ap)))
            return rc;
    }
    /* unlisted slots: constant 0 about the slot's unit axis (OpenSim's defaults) */
    for (int s = 0; s < 6; ++s) {
        if (used[s]) continue;
        j->axes[s].axis[s % 3] = 1.0;
        tlbf_error e;
        if ((rc = tlbf_function_make_constant(&j->axes[s].function, 0.0, &e)))
            return mj_rfail(r, rc, "%s: %s", path, e.message);
    }
    return TLBF_OK;
}

static int read_joint(rd *r, const json_t *v, const char *name, const char *path)
{
    int rc;
    const char *type;
    if ((rc = mj_get_str(r, v, "type", &type, 1, NULL, path))) return rc;
    if (tlbf_model_find_joint(r->d, name) >= 0)
        return mj_rfail(r, TLBF_EINVAL, "%s: joint name '%s' used twice", path, name);
    const int t = tlbf_joint_type_from_name(type);
    if (t < 0)
        return mj_rfail(
            r, TLBF_EINVAL,
            "%s: unknown joint type '%s' (weld, pin, universal, gimbal, ball, free, custom)", path,
            type);
    int parent, child;
    if ((rc = ref_body(r, v, "parent", &parent, path)) ||
        (rc = ref_body(r, v, "child", &child, path)))
        return rc;
    int ji = tlbf_model_add_joint(r->d, name, (tlbf_joint_type)t, parent, child, r->err);
    if (ji < 0) return ji;
    tlbf_joint_desc *j = &r->d->joints[ji];
    if ((rc = get_frame(r, v, "in_parent", &j->in_parent, path)) ||
        (rc = get_frame(r, v, "in_child", &j->in_child, path)) ||
        (rc = ref_coords(r, v, "coordinates", j->coords, &j->n_coords, 0, path)))
        return rc;
    for (int k = 0; k < j->n_coords; ++k) {
        tlbf_coordinate_desc *c = &r->d->coords[j->coords[k]];
        if (c->joint >= 0)
            return mj_rfail(r, TLBF_EINVAL, "%s: coordinate '%s' already belongs to joint '%s'",
                            path, c->name, r->d->joints[c->joint].name);
        c->joint = ji;
    }
    if (t == TLBF_JOINT_CUSTOM) {
        if ((rc = read_axes(r, v, j, path))) return rc;
    } else if (json_object_get(v, "axes")) {
        return mj_rfail(r, TLBF_EINVAL, "%s: only custom joints have 'axes'", path);
    }
    return TLBF_OK;
}

int mj_read_joints(rd *r, const json_t *root)
{
    const json_t *arr;
    int rc = get_array(r, root, "joints", &arr, "");
    if (rc) return rc;
    static const char *const keys[] = {"name",     "type",        "parent", "child", "in_parent",
                                       "in_child", "coordinates", "axes",   NULL};
    if ((rc = for_each_element(r, arr, "joints", "name", keys, read_joint))) return rc;
    /* every coordinate has a joint; infer motion and range when not given */
    for (int c = 0; c < r->d->n_coords; ++c) {
        tlbf_coordinate_desc *cd = &r->d->coords[c];
        if (cd->joint < 0)
            return mj_rfail(r, TLBF_EINVAL,
                            "coordinates[%d] '%s': no joint lists it in its 'coordinates'", c,
                            cd->name);
        const tlbf_joint_desc *j = &r->d->joints[cd->joint];
        if (!r->coord_has_motion[c]) {
            int rot = 0, tr = 0;
            if (j->type == TLBF_JOINT_FREE) {
                for (int k = 3; k < 6; ++k)
                    tr |= j->coords[k] == c;
                rot = !tr;
            } else if (j->type == TLBF_JOINT_CUSTOM) {
                for (int s = 0; s < 6; ++s)
                    for (int k = 0; k < j->axes[s].n_coords; ++k)
                        if (j->axes[s].coords[k] == c) {
                            if (s < 3)
                                rot = 1;
                            else
                                tr = 1;
                        }
            }
            cd->motion = tr && !rot ? TLBF_MOTION_TRANSLATIONAL : TLBF_MOTION_ROTATIONAL;
        }
        if (!r->coord_has_range[c]) tlbf_coordinate_default_range(cd->motion, cd->range);
    }
    return TLBF_OK;
}

static int read_coupling(rd *r, const json_t *v, const char *name, const char *path)
{
    int rc;
    int ci = tlbf_model_add_coupling(r->d, name, r->err);
    if (ci < 0) return ci;
    tlbf_coupling_desc *c = &r->d->couplings[ci];
    const json_t *dep = json_object_get(v, "dependent");
    if (!dep) return mj_rfail(r, TLBF_EINVAL, "%s: missing 'dependent'", path);
    if ((rc = ref_coord_value(r, dep, &c->dependent, path, "dependent")) ||
        (rc = ref_coords(r, v, "independent", c->independent, &c->n_independent, 1, path)) ||
        (rc = get_bool(r, v, "active", &c->active, c->active, path)))
        return rc;
    if (c->n_independent == 0)
        return mj_rfail(r, TLBF_EINVAL, "%s: 'independent' lists no coordinate", path);
    if (!json_object_get(v, "function"))
        return mj_rfail(r, TLBF_EINVAL, "%s: missing 'function'", path);
    if ((rc = read_function(r, json_object_get(v, "function"), c->n_independent, &c->function,
                            path)))
        return rc;
    return TLBF_OK;
}

int mj_read_couplings(rd *r, const json_t *root)
{
    static const char *const keys[] = {"name",     "dependent", "independent",
                                       "function", "active",    NULL};
    return read_elements(r, root, "couplings", "name", keys, read_coupling);
}

const char *const mj_wrap_names[4] = {"sphere", "cylinder", "ellipsoid", "torus"};

static int read_wrap_object(rd *r, const json_t *v, const char *name, const char *path)
{
    int rc;
    const char *type, *quadrant;
    if ((rc = mj_get_str(r, v, "type", &type, 1, NULL, path))) return rc;
    const int t = name_index(type, mj_wrap_names, 4);
    if (t < 0)
        return mj_rfail(r, TLBF_EINVAL,
                        "%s: unknown wrap object type '%s' (sphere, cylinder, ellipsoid, torus)",
                        path, type);
    int body;
    if ((rc = ref_body(r, v, "body", &body, path))) return rc;
    if (tlbf_model_find_wrap_object(r->d, name) >= 0)
        return mj_rfail(r, TLBF_EINVAL, "%s: wrap object name '%s' used twice", path, name);
    int wi = tlbf_model_add_wrap_object(r->d, name, (tlbf_wrap_type)t, body, r->err);
    if (wi < 0) return wi;
    tlbf_wrap_object_desc *w = &r->d->wrap_objects[wi];
    if ((rc = mj_get_vec(r, v, "translation", w->frame.translation, 3, 0, NULL, path)) ||
        (rc = mj_get_vec(r, v, "rotation_xyz", w->frame.rotation_xyz, 3, 0, NULL, path)) ||
        (rc = get_bool(r, v, "active", &w->active, w->active, path)) ||
        (rc = mj_get_str(r, v, "quadrant", &quadrant, 0, NULL, path)))
        return rc;
    /* absent: the builder's default, "all" */
    if (quadrant && strlen(quadrant) >= sizeof w->quadrant)
        return mj_rfail(r, TLBF_EINVAL, "%s: quadrant '%s' (all, x, -x, y, -y, z, -z)", path,
                        quadrant);
    if (quadrant) memcpy(w->quadrant, quadrant, strlen(quadrant) + 1);
    switch (w->type) {
    case TLBF_WRAP_SPHERE: rc = get_num(r, v, "radius", &w->radius, 1, 0, path); break;
    case TLBF_WRAP_CYLINDER:
        if (!(rc = get_num(r, v, "radius", &w->radius, 1, 0, path)))
            rc = get_num(r, v, "length", &w->length, 1, 0, path);
        break;
    case TLBF_WRAP_ELLIPSOID: rc = mj_get_vec(r, v, "radii", w->radii, 3, 1, NULL, path); break;
    case TLBF_WRAP_TORUS:
        if (!(rc = get_num(r, v, "inner_radius", &w->inner_radius, 1, 0, path)))
            rc = get_num(r, v, "outer_radius", &w->outer_radius, 1, 0, path);
        break;
    }
    if (rc) return rc;
    return TLBF_OK;
}

int mj_read_wrap_objects(rd *r, const json_t *root)
{
    static const char *const keys[] = {
        "name",  "type",         "body",         "translation", "rotation_xyz", "radius", "length",
        "radii", "inner_radius", "outer_radius", "quadrant",    "active",       NULL};
    return read_elements(r, root, "wrap_objects", "name", keys, read_wrap_object);
}

const char *const mj_point_names[3] = {"fixed", "conditional", "moving"};

static int read_point(rd *r, const json_t *v, tlbf_muscle_desc *m, const char *mpath, size_t i)
{
    char path[512];
    snprintf(path, sizeof path, "%.300s: path_points[%zu]", mpath, i);
    const char *name, *type;
    int rc;
    if ((rc = mj_need_object(r, v, path)) || (rc = mj_get_str(r, v, "name", &name, 0, "", path)) ||
        (rc = mj_get_str(r, v, "type", &type, 0, "fixed", path)))
        return rc;
    if (name[0]) snprintf(path, sizeof path, "%.300s: path_points[%zu] '%.100s'", mpath, i, name);
    const int t = name_index(type, mj_point_names, 3);
    if (t < 0)
        return mj_rfail(r, TLBF_EINVAL,
                        "%s: unknown path point type '%s' (fixed, conditional, moving)", path,
                        type);
    static const char *const kf[] = {"name", "type", "body", "location", NULL};
    static const char *const kc[] = {"name",       "type",  "body", "location",
                                     "coordinate", "range", NULL};
    static const char *const km[] = {"name", "type", "body", "location", "x", "y", "z", NULL};
    if ((rc = mj_check_keys(r, v, t == 0 ? kf : t == 1 ? kc : km, path))) return rc;
    int body;
    if ((rc = ref_body(r, v, "body", &body, path))) return rc;
    int pi_ = tlbf_muscle_add_point(m, name, (tlbf_path_point_type)t, body, r->err);
    if (pi_ < 0) return pi_;
    tlbf_path_point_desc *p = &m->points[pi_];
    if ((rc = mj_get_vec(r, v, "location", p->location, 3, t != TLBF_POINT_MOVING, NULL, path)))
        return rc;
    if (t == TLBF_POINT_CONDITIONAL) {
        const json_t *cv = json_object_get(v, "coordinate");
        if (!cv) return mj_rfail(r, TLBF_EINVAL, "%s: missing 'coordinate'", path);
        if ((rc = ref_coord_value(r, cv, &p->coordinate, path, "coordinate")) ||
            (rc = mj_get_vec(r, v, "range", p->range, 2, 1, NULL, path)))
            return rc;
    } else if (t == TLBF_POINT_MOVING) {
        static const char *const ka[] = {"coordinate", "function", NULL};
        for (int a = 0; a < 3; ++a) {
            const char key[2] = {(char)('x' + a), '\0'};
            char apath[560];
            snprintf(apath, sizeof apath, "%s: %s", path, key);
            const json_t *av = json_object_get(v, key);
            if (!av) {
                /* a constant at the given location */
                tlbf_error e;
                if ((rc = tlbf_function_make_constant(&p->moving_function[a], p->location[a], &e)))
                    return mj_rfail(r, rc, "%s: %s", apath, e.message);
                continue;
            }
            if ((rc = mj_need_object(r, av, apath)) || (rc = mj_check_keys(r, av, ka, apath)))
                return rc;
            const json_t *cv = json_object_get(av, "coordinate");
            if (cv && !json_is_null(cv) &&
                (rc = ref_coord_value(r, cv, &p->moving_coordinate[a], apath, "coordinate")))
                return rc;
            const json_t *fv = json_object_get(av, "function");
            if (!fv) return mj_rfail(r, TLBF_EINVAL, "%s: missing 'function'", apath);
            if ((rc = read_function(r, fv, p->moving_coordinate[a] >= 0 ? 1 : 0,
                                    &p->moving_function[a], apath)))
                return rc;
        }
    }
    return TLBF_OK;
}

/* "curves": {"active_force_length": <function>, ...}: functions of one
 * argument (docs/model-format.md). */
static int read_curves(rd *r, const json_t *v, tlbf_muscle_desc *m, const char *path)
{
    const json_t *curves = json_object_get(v, "curves");
    if (!curves) return TLBF_OK;
    char cp[350];
    snprintf(cp, sizeof cp, "%.300s: curves", path);
    int rc;
    if ((rc = mj_need_object(r, curves, cp))) return rc;
    const char *key;
    json_t *fv;
    json_object_foreach((json_t *)curves, key, fv)
    {
        int k = 0, *has = NULL;
        while (k < TLBF_MUSCLE_CURVE_COUNT && strcmp(key, tlbf_muscle_curve_name(k)))
            ++k;
        if (k == TLBF_MUSCLE_CURVE_COUNT)
            return mj_rfail(r, TLBF_EINVAL,
                            "%s: unknown curve '%s' (active_force_length, passive_force_length, "
                            "tendon_force_length, force_velocity)",
                            cp, key);
        char fp[420];
        snprintf(fp, sizeof fp, "%s: %s", cp, key);
        tlbf_function *f = tlbf_muscle_curve(m, k, &has);
        if ((rc = read_function(r, fv, 1, f, fp))) return rc;
        *has = 1;
    }
    return TLBF_OK;
}

static int read_muscle(rd *r, const json_t *v, const char *name, const char *path)
{
    int rc;
    const char *cls;
    if ((rc = mj_get_str(r, v, "class", &cls, 1, NULL, path))) return rc;
    if (tlbf_model_find_muscle(r->d, name) >= 0)
        return mj_rfail(r, TLBF_EINVAL, "%s: muscle name '%s' used twice", path, name);
    int mi = tlbf_model_add_muscle(r->d, name, cls, r->err);
    if (mi < 0) return mi;
    tlbf_muscle_desc *m = &r->d->muscles[mi];
    if ((rc = get_num(r, v, "max_isometric_force", &m->max_isometric_force, 1, 0, path)) ||
        (rc = get_num(r, v, "optimal_fiber_length", &m->optimal_fiber_length, 0, 0, path)) ||
        (rc = get_num(r, v, "tendon_slack_length", &m->tendon_slack_length, 0, 0, path)) ||
        (rc = get_num(r, v, "pennation_angle", &m->pennation_angle, 0, 0, path)) ||
        (rc = get_num(r, v, "max_contraction_velocity", &m->max_contraction_velocity, 0, 0, path)))
        return rc;
    const json_t *params = json_object_get(v, "parameters");
    if (params) {
        char pp[350];
        snprintf(pp, sizeof pp, "%s: parameters", path);
        if ((rc = mj_need_object(r, params, pp))) return rc;
        const char *key;
        json_t *pv;
        json_object_foreach((json_t *)params, key, pv)
        {
            double value;
            if ((rc = as_number(r, pv, &value, pp, key))) return rc;
            if ((rc = tlbf_muscle_add_param(m, key, value, r->err)) < 0) return rc;
        }
    }
    if ((rc = read_curves(r, v, m, path))) return rc;
    const json_t *pts;
    if ((rc = get_array(r, v, "path_points", &pts, ""))) return rc;
    size_t k;
    const json_t *pv;
    json_array_foreach(pts, k, pv) if ((rc = read_point(r, pv, m, path, k))) return rc;
    const json_t *wraps;
    if ((rc = get_array(r, v, "path_wraps", &wraps, ""))) return rc;
    static const char *const wk[] = {"wrap_object", "method", "range", NULL};
    json_array_foreach(wraps, k, pv)
    {
        char wp[400];
        snprintf(wp, sizeof wp, "%s: path_wraps[%zu]", path, k);
        const char *obj, *method;
        double range[2];
        const double all[2] = {-1, -1};
        if ((rc = mj_need_object(r, pv, wp)) || (rc = mj_check_keys(r, pv, wk, wp)) ||
            (rc = mj_get_str(r, pv, "wrap_object", &obj, 1, NULL, wp)) ||
            (rc = mj_get_str(r, pv, "method", &method, 0, "", wp)) ||
            (rc = mj_get_vec(r, pv, "range", range, 2, 0, all, wp)))
            return rc;
        const int wo = tlbf_model_find_wrap_object(r->d, obj);
        if (wo < 0)
            return mj_rfail(r, TLBF_EINVAL,
                            "%s: wrap_object '%s' is not a wrap object of the model", wp, obj);
        if (range[0] != floor(range[0]) || range[1] != floor(range[1]) || fabs(range[0]) > 1e6 ||
            fabs(range[1]) > 1e6)
            return mj_rfail(r, TLBF_EINVAL,
                            "%s: 'range' must be two integers (1-based point indices, or -1 -1)",
                            wp);
        if ((rc = tlbf_muscle_add_wrap(m, wo, method, (int)range[0], (int)range[1], r->err)) < 0)
            return rc;
    }
    return TLBF_OK;
}

int mj_read_muscles(rd *r, const json_t *root)
{
    static const char *const keys[] = {"name",
                                       "class",
                                       "max_isometric_force",
                                       "optimal_fiber_length",
                                       "tendon_slack_length",
                                       "pennation_angle",
                                       "max_contraction_velocity",
                                       "parameters",
                                       "path_points",
                                       "path_wraps",
                                       "curves",
                                       NULL};
    return read_elements(r, root, "muscles", "name", keys, read_muscle);
}

static int read_mesh(rd *r, const json_t *v, const char *file, const char *path)
{
    int rc, body;
    if ((rc = ref_body(r, v, "body", &body, path))) return rc;
    int mi = tlbf_model_add_mesh(r->d, file, body, r->err);
    if (mi < 0) return mi;
    tlbf_mesh_desc *m = &r->d->meshes[mi];
    /* absent scale: the builder's default (1 1 1) */
    if ((rc = mj_get_vec(r, v, "scale", m->scale, 3, 0, m->scale, path)) ||
        (rc = mj_get_vec(r, v, "translation", m->offset.translation, 3, 0, NULL, path)) ||
        (rc = mj_get_vec(r, v, "rotation_xyz", m->offset.rotation_xyz, 3, 0, NULL, path)))
        return rc;
    return TLBF_OK;
}

int mj_read_meshes(rd *r, const json_t *root)
{
    static const char *const keys[] = {"file",        "body",         "scale",
                                       "translation", "rotation_xyz", NULL};
    return read_elements(r, root, "meshes", "file", keys, read_mesh);
}
