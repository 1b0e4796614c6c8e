/* model_json.c - the native model format (docs/model-format.md): reader with
 * variants, writer, and tlbf_model_read's dispatch by extension.
 *
 * Elements refer to each other by name (bodies, joints, coordinates, wrap
 * objects), so files can be written by hand. Each number is written as the
 * shortest decimal (at most 17 digits) that reads back as the same double,
 * so read -> write -> read is exact. JSON through
 * jansson; the schema walk is hand-written because jansson has no schema
 * validator and the messages must name the element ("model.json: joints[2]
 * 'elbow': unknown joint type 'hinge'"). */
#include "tlbf_model.h"

#include <ctype.h>
#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const double pi = 3.14159265358979323846;

/* ================================================================ reader */

typedef struct rd {
    const char *source;     /* file name for messages */
    char prefix[160];       /* "variant 'x': " or "" */
    tlbf_model_desc *d;
    tlbf_error *err;
    signed char *coord_has_range;   /* per coordinate: range given */
    signed char *coord_has_motion;  /* per coordinate: motion given */
} rd;

static int rfail(rd *r, int code, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static int rfail(rd *r, int code, const char *fmt, ...)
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
static void describe(const json_t *v, char *buf, size_t size)
{
    if (json_is_string(v))
        snprintf(buf, size, "the string \"%.40s\"", json_string_value(v));
    else
        snprintf(buf, size, "%s", kind_of(v));
}

/* Unknown keys are errors (they are typos); keys starting with '_' are comments. */
static int check_keys(rd *r, const json_t *obj, const char *const *allowed, const char *path)
{
    const char *key;
    json_t *v;
    json_object_foreach((json_t *)obj, key, v) {
        (void)v;
        if (key[0] == '_')
            continue;
        int ok = 0;
        for (const char *const *a = allowed; *a && !ok; ++a)
            ok = strcmp(*a, key) == 0;
        if (!ok) {
            char list[400] = "";
            size_t len = 0;
            for (const char *const *a = allowed; *a; ++a) {
                int w = snprintf(list + len, sizeof list - len, "%s%s", len ? ", " : "", *a);
                if (w < 0 || (size_t)w >= sizeof list - len)
                    break;
                len += (size_t)w;
            }
            return rfail(r, TLBF_EINVAL, "%s: unknown key '%s' (allowed: %s)", path, key, list);
        }
    }
    return TLBF_OK;
}

static int need_object(rd *r, const json_t *v, const char *path)
{
    if (!json_is_object(v)) {
        char got[80];
        describe(v, got, sizeof got);
        return rfail(r, TLBF_EINVAL, "%s must be an object, not %s", path, got);
    }
    return TLBF_OK;
}

static int as_number(rd *r, const json_t *v, double *out, const char *path, const char *key)
{
    *out = 0.0;
    if (!json_is_number(v)) {
        char got[80];
        describe(v, got, sizeof got);
        return rfail(r, TLBF_ENUMERIC, "%s: '%s' must be a finite number, not %s%s", path, key, got,
                     json_is_string(v) ? " (JSON has no NaN or infinity)" : "");
    }
    *out = json_number_value(v);
    if (!isfinite(*out))
        return rfail(r, TLBF_ENUMERIC, "%s: '%s' is not finite", path, key);
    return TLBF_OK;
}

/* obj[key] as a number; absent -> def (or an error when required). */
static int get_num(rd *r, const json_t *obj, const char *key, double *out, int required,
                   double def, const char *path)
{
    *out = def;
    const json_t *v = json_object_get(obj, key);
    if (!v) {
        if (required)
            return rfail(r, TLBF_EINVAL, "%s: missing '%s'", path, key);
        *out = def;
        return TLBF_OK;
    }
    return as_number(r, v, out, path, key);
}

/* obj[key] as exactly n numbers; absent -> zeros/def (or an error). */
static int get_vec(rd *r, const json_t *obj, const char *key, double *out, size_t n,
                   int required, const double *def, const char *path)
{
    const json_t *v = json_object_get(obj, key);
    if (!v) {
        if (required)
            return rfail(r, TLBF_EINVAL, "%s: missing '%s'", path, key);
        for (size_t i = 0; i < n; ++i)
            out[i] = def ? def[i] : 0.0;
        return TLBF_OK;
    }
    if (!json_is_array(v) || json_array_size(v) != n) {
        char got[80];
        describe(v, got, sizeof got);
        if (json_is_array(v))
            snprintf(got, sizeof got, "an array of %zu", json_array_size(v));
        return rfail(r, TLBF_EINVAL, "%s: '%s' must be an array of %zu numbers, not %s", path, key, n, got);
    }
    for (size_t i = 0; i < n; ++i) {
        char k[64];
        snprintf(k, sizeof k, "%s[%zu]", key, i);
        int rc = as_number(r, json_array_get(v, i), &out[i], path, k);
        if (rc)
            return rc;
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
    if (!v)
        return rfail(r, TLBF_EINVAL, "%s: missing '%s'", path, key);
    if (!json_is_array(v)) {
        char got[80];
        describe(v, got, sizeof got);
        return rfail(r, TLBF_EINVAL, "%s: '%s' must be an array of numbers, not %s", path, key, got);
    }
    const size_t m = json_array_size(v);
    if ((int)m < min_n)
        return rfail(r, TLBF_EINVAL, "%s: '%s' needs at least %d number%s", path, key, min_n, min_n == 1 ? "" : "s");
    double *p = malloc((m ? m : 1) * sizeof *p);
    if (!p)
        return rfail(r, TLBF_ENOMEM, "out of memory");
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

static int get_str(rd *r, const json_t *obj, const char *key, const char **out, int required,
                   const char *def, const char *path)
{
    *out = def ? def : "";
    const json_t *v = json_object_get(obj, key);
    if (!v) {
        if (required)
            return rfail(r, TLBF_EINVAL, "%s: missing '%s'", path, key);
        *out = def;
        return TLBF_OK;
    }
    if (!json_is_string(v)) {
        char got[80];
        describe(v, got, sizeof got);
        return rfail(r, TLBF_EINVAL, "%s: '%s' must be a string, not %s", path, key, got);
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
        describe(v, got, sizeof got);
        return rfail(r, TLBF_EINVAL, "%s: '%s' must be true or false, not %s", path, key, got);
    }
    *out = json_is_true(v);
    return TLBF_OK;
}

/* An array member (absent = empty); each entry must be an object. */
static int get_array(rd *r, const json_t *obj, const char *key, const json_t **out, const char *path)
{
    const json_t *v = json_object_get(obj, key);
    *out = v;
    if (v && !json_is_array(v)) {
        char got[80];
        describe(v, got, sizeof got);
        return rfail(r, TLBF_EINVAL, "%s'%s' must be an array, not %s", path, key, got);
    }
    return TLBF_OK;
}

static int get_frame(rd *r, const json_t *obj, const char *key, tlbf_frame_desc *f, const char *path)
{
    const json_t *v = json_object_get(obj, key);
    memset(f, 0, sizeof *f);
    if (!v)
        return TLBF_OK;
    char p[300];
    snprintf(p, sizeof p, "%s: %s", path, key);
    static const char *const keys[] = {"translation", "rotation_xyz", NULL};
    int rc;
    if ((rc = need_object(r, v, p)) || (rc = check_keys(r, v, keys, p)) ||
        (rc = get_vec(r, v, "translation", f->translation, 3, 0, NULL, p)) ||
        (rc = get_vec(r, v, "rotation_xyz", f->rotation_xyz, 3, 0, NULL, p)))
        return rc;
    return TLBF_OK;
}

/* Resolve a name of some kind; -1 with an error when absent. */
static int ref_body(rd *r, const json_t *obj, const char *key, int *out, const char *path)
{
    const char *s = NULL;
    int rc = get_str(r, obj, key, &s, 1, NULL, path);
    if (rc)
        return rc;
    *out = tlbf_model_find_body(r->d, s);
    if (*out < 0)
        return rfail(r, TLBF_EINVAL, "%s: %s '%s' is not a body of the model", path, key, s);
    return TLBF_OK;
}

static int ref_coord_value(rd *r, const json_t *v, int *out, const char *path, const char *what)
{
    if (!json_is_string(v)) {
        char got[80];
        describe(v, got, sizeof got);
        return rfail(r, TLBF_EINVAL, "%s: %s must be a coordinate name, not %s", path, what, got);
    }
    *out = tlbf_model_find_coordinate(r->d, json_string_value(v));
    if (*out < 0)
        return rfail(r, TLBF_EINVAL, "%s: %s '%s' is not a coordinate of the model", path, what,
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
        if (required)
            return rfail(r, TLBF_EINVAL, "%s: missing '%s'", path, key);
        return TLBF_OK;
    }
    if (!json_is_array(v) || json_array_size(v) > 6)
        return rfail(r, TLBF_EINVAL, "%s: '%s' must be an array of at most 6 coordinate names", path, key);
    for (size_t i = 0; i < json_array_size(v); ++i) {
        char what[64];
        snprintf(what, sizeof what, "%s[%zu]", key, i);
        int rc = ref_coord_value(r, json_array_get(v, i), &out[i], path, what);
        if (rc)
            return rc;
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

static const char *fn_type_name(tlbf_function_type t)
{
    for (size_t i = 0; i < sizeof fn_types / sizeof *fn_types; ++i)
        if (fn_types[i].type == t)
            return fn_types[i].name;
    return NULL;
}

/* A function taking `n_args` arguments (the coordinates of its context). */
static int read_function(rd *r, const json_t *v, int n_args, tlbf_function *f, const char *where)
{
    char path[400];
    snprintf(path, sizeof path, "%s: function", where);
    memset(f, 0, sizeof *f);
    int rc = need_object(r, v, path);
    if (rc)
        return rc;
    const char *tname;
    if ((rc = get_str(r, v, "type", &tname, 1, NULL, path)))
        return rc;
    int found = -1;
    for (size_t i = 0; i < sizeof fn_types / sizeof *fn_types; ++i)
        if (strcmp(fn_types[i].name, tname) == 0)
            found = (int)i;
    if (found < 0)
        return rfail(r, TLBF_EINVAL,
                     "%s: unknown function type '%s' (constant, linear, natural_cubic_spline, "
                     "simm_spline, piecewise_linear, polynomial)", path, tname);
    f->type = fn_types[found].type;
    if ((rc = get_num(r, v, "scale", &f->scale, 0, 1.0, path)))
        return rc;
    double nargs_d;
    switch (f->type) {
    case TLBF_FN_CONSTANT: {
        static const char *const keys[] = {"type", "value", "scale", "n_args", NULL};
        if ((rc = check_keys(r, v, keys, path)))
            return rc;
        double value;
        if ((rc = get_num(r, v, "value", &value, 1, 0, path)) ||
            (rc = get_num(r, v, "n_args", &nargs_d, 0, n_args, path)))
            return rc;
        if (nargs_d != floor(nargs_d) || nargs_d < 0 || nargs_d > 6)
            return rfail(r, TLBF_EINVAL, "%s: 'n_args' must be an integer 0..6", path);
        f->n_args = (int)nargs_d;
        f->n = 1;
        f->c = malloc(sizeof *f->c);
        if (!f->c)
            return rfail(r, TLBF_ENOMEM, "out of memory");
        f->c[0] = value;
        break;
    }
    case TLBF_FN_LINEAR:
    case TLBF_FN_POLYNOMIAL: {
        static const char *const keys[] = {"type", "coefficients", "scale", NULL};
        if ((rc = check_keys(r, v, keys, path)) ||
            (rc = get_list(r, v, "coefficients", &f->c, &f->n, 1, path)))
            return rc;
        f->n_args = f->type == TLBF_FN_LINEAR ? f->n - 1 : 1;
        if (f->type == TLBF_FN_LINEAR && f->n_args != n_args)
            return rfail(r, TLBF_EINVAL,
                         "%s: a linear function of %d coordinate%s needs %d coefficients "
                         "(one slope per coordinate, then the intercept), not %d",
                         path, n_args, n_args == 1 ? "" : "s", n_args + 1, f->n);
        break;
    }
    default: {
        static const char *const keys[] = {"type", "x", "y", "scale", NULL};
        int ny;
        if ((rc = check_keys(r, v, keys, path)) ||
            (rc = get_list(r, v, "x", &f->x, &f->n, 1, path)) ||
            (rc = get_list(r, v, "y", &f->y, &ny, 1, path)))
            return rc;
        if (ny != f->n)
            return rfail(r, TLBF_EINVAL, "%s: 'x' has %d values but 'y' has %d", path, f->n, ny);
        f->n_args = 1;
        break;
    }
    }
    if (f->type != TLBF_FN_CONSTANT && f->n_args != n_args)
        return rfail(r, TLBF_EINVAL, "%s: a %s function takes %d argument%s, but %d coordinate%s given",
                     path, tname, f->n_args, f->n_args == 1 ? "" : "s", n_args,
                     n_args == 1 ? " is" : "s are");
    tlbf_error e;
    tlbf_error_clear(&e);
    if ((rc = tlbf_function_prepare(f, &e)))
        return rfail(r, rc, "%s: %s", path, e.message);
    return TLBF_OK;
}

/* "function" member; absent: identity for one argument, constant 0 for none. */
static int read_function_member(rd *r, const json_t *obj, int n_args, tlbf_function *f,
                                const char *where)
{
    const json_t *v = json_object_get(obj, "function");
    if (v)
        return read_function(r, v, n_args, f, where);
    tlbf_error e;
    int rc;
    if (n_args == 0)
        rc = tlbf_function_make_constant(f, 0.0, &e);
    else if (n_args == 1) {
        const double one = 1.0;
        rc = tlbf_function_make_linear(f, 1, &one, 0.0, &e);
    } else
        return rfail(r, TLBF_EINVAL, "%s: missing 'function' (needed for %d coordinates)", where, n_args);
    return rc ? rfail(r, rc, "%s: %s", where, e.message) : TLBF_OK;
}

/* ------------------------------------------------------------- elements */

/* Index of s among the n names of a kind (joint types, ...), or -1. */
static int name_index(const char *s, const char *const *names, int n)
{
    for (int k = 0; k < n; ++k)
        if (strcmp(s, names[k]) == 0)
            return k;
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
    json_array_foreach(arr, i, v) {
        char path[300];
        snprintf(path, sizeof path, "%s[%zu]", array_key, i);
        const char *name;
        int rc;
        if ((rc = need_object(r, v, path)) || (rc = get_str(r, v, name_key, &name, 1, NULL, path)))
            return rc;
        snprintf(path, sizeof path, "%s[%zu] '%.200s'", array_key, i, name);
        if ((rc = check_keys(r, v, keys, path)) || (rc = read(r, v, name, path)))
            return rc;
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
        return rfail(r, TLBF_EINVAL, "%s: a body named '%s' exists already%s", path, name,
                     tlbf_model_find_body(r->d, name) == 0 ? " (the ground is implicit)" : "");
    int b = tlbf_model_add_body(r->d, name, r->err);
    if (b < 0)
        return b;
    tlbf_body_desc *bd = &r->d->bodies[b];
    if ((rc = get_num(r, v, "mass", &bd->mass, 1, 0, path)) ||
        (rc = get_vec(r, v, "mass_center", bd->mass_center, 3, 0, NULL, path)) ||
        (rc = get_vec(r, v, "inertia", bd->inertia, 6, 0, NULL, path)))
        return rc;
    if (bd->mass < 0)
        return rfail(r, TLBF_ENUMERIC, "%s: mass %g must be positive", path, bd->mass);
    return TLBF_OK;
}

static int read_bodies(rd *r, const json_t *root)
{
    static const char *const keys[] = {"name", "mass", "mass_center", "inertia", NULL};
    return read_elements(r, root, "bodies", "name", keys, read_body);
}

static const char *const motion_names[] = {"rotational", "translational", "coupled"};

static int read_coordinate(rd *r, const json_t *v, const char *name, const char *path)
{
    int rc;
    const char *motion;
    const int prev = tlbf_model_find_coordinate(r->d, name);
    if (prev >= 0)
        return rfail(r, TLBF_EINVAL, "%s: coordinate name '%s' used twice (also coordinates[%d])",
                     path, name, prev);
    int c = tlbf_model_add_coordinate(r->d, name, -1, TLBF_MOTION_ROTATIONAL, r->err);
    if (c < 0)
        return c;
    tlbf_coordinate_desc *cd = &r->d->coords[c];
    if ((rc = get_str(r, v, "motion", &motion, 0, NULL, path)))
        return rc;
    if (motion) {
        const int m = name_index(motion, motion_names, 3);
        if (m < 0)
            return rfail(r, TLBF_EINVAL, "%s: unknown motion '%s' (rotational, translational, coupled)",
                         path, motion);
        cd->motion = (tlbf_motion_type)m;
        r->coord_has_motion[c] = 1;
    }
    r->coord_has_range[c] = json_object_get(v, "range") != NULL;
    if ((rc = get_vec(r, v, "range", cd->range, 2, 0, NULL, path)) ||
        (rc = get_num(r, v, "default_value", &cd->default_value, 0, 0, path)) ||
        (rc = get_num(r, v, "default_speed", &cd->default_speed, 0, 0, path)) ||
        (rc = get_bool(r, v, "locked", &cd->locked, 0, path)) ||
        (rc = get_bool(r, v, "clamped", &cd->clamped, 0, path)))
        return rc;
    if (r->coord_has_range[c] && cd->range[0] > cd->range[1])
        return rfail(r, TLBF_EINVAL, "%s: range [%g, %g] has min > max", path, cd->range[0], cd->range[1]);
    return TLBF_OK;
}

static int read_coordinates(rd *r, const json_t *root)
{
    const json_t *arr;
    int rc = get_array(r, root, "coordinates", &arr, "");
    if (rc || !arr)
        return rc;
    const size_t n = json_array_size(arr);
    r->coord_has_range = calloc(n ? n : 1, 1);
    r->coord_has_motion = calloc(n ? n : 1, 1);
    if (!r->coord_has_range || !r->coord_has_motion)
        return rfail(r, TLBF_ENOMEM, "out of memory");
    static const char *const keys[] = {"name", "range", "default_value", "default_speed",
                                       "locked", "clamped", "motion", NULL};
    return for_each_element(r, arr, "coordinates", "name", keys, read_coordinate);
}

static const char *const joint_names[TLBF_JOINT_TYPE_COUNT] = {
    "weld", "pin", "universal", "gimbal", "ball", "free", "custom"};

static int read_axes(rd *r, const json_t *v, tlbf_joint_desc *j, const char *path)
{
    const json_t *arr;
    int rc = get_array(r, v, "axes", &arr, path);
    if (rc)
        return rc;
    if (!arr)
        return rfail(r, TLBF_EINVAL, "%s: a custom joint needs 'axes'", path);
    int used[6] = {0};
    int n_rot = 0, n_tr = 0;
    static const char *const keys[] = {"type", "axis", "coordinates", "function", NULL};
    size_t i;
    const json_t *a;
    json_array_foreach(arr, i, a) {
        char ap[400];
        snprintf(ap, sizeof ap, "%s: axes[%zu]", path, i);
        const char *type;
        if ((rc = need_object(r, a, ap)) || (rc = check_keys(r, a, keys, ap)) ||
            (rc = get_str(r, a, "type", &type, 1, NULL, ap)))
            return rc;
        int slot;
        if (strcmp(type, "rotation") == 0) {
            if (n_rot == 3)
                return rfail(r, TLBF_EINVAL, "%s: more than 3 rotation axes", ap);
            slot = n_rot++;
        } else if (strcmp(type, "translation") == 0) {
            if (n_tr == 3)
                return rfail(r, TLBF_EINVAL, "%s: more than 3 translation axes", ap);
            slot = 3 + n_tr++;
        } else {
            return rfail(r, TLBF_EINVAL, "%s: unknown axis type '%s' (rotation, translation)", ap, type);
        }
        tlbf_axis_desc *ax = &j->axes[slot];
        used[slot] = 1;
        if ((rc = get_vec(r, a, "axis", ax->axis, 3, 1, NULL, ap)) ||
            (rc = ref_coords(r, a, "coordinates", ax->coords, &ax->n_coords, 0, ap)) ||
            (rc = read_function_member(r, a, ax->n_coords, &ax->function, ap)))
            return rc;
    }
    /* unlisted slots: constant 0 about the slot's unit axis (OpenSim's defaults) */
    for (int s = 0; s < 6; ++s) {
        if (used[s])
            continue;
        j->axes[s].axis[s % 3] = 1.0;
        tlbf_error e;
        if ((rc = tlbf_function_make_constant(&j->axes[s].function, 0.0, &e)))
            return rfail(r, rc, "%s: %s", path, e.message);
    }
    return TLBF_OK;
}

static int read_joint(rd *r, const json_t *v, const char *name, const char *path)
{
    int rc;
    const char *type;
    if ((rc = get_str(r, v, "type", &type, 1, NULL, path)))
        return rc;
    if (tlbf_model_find_joint(r->d, name) >= 0)
        return rfail(r, TLBF_EINVAL, "%s: joint name '%s' used twice", path, name);
    const int t = name_index(type, joint_names, TLBF_JOINT_TYPE_COUNT);
    if (t < 0)
        return rfail(r, TLBF_EINVAL,
                     "%s: unknown joint type '%s' (weld, pin, universal, gimbal, ball, free, custom)",
                     path, type);
    int parent, child;
    if ((rc = ref_body(r, v, "parent", &parent, path)) || (rc = ref_body(r, v, "child", &child, path)))
        return rc;
    int ji = tlbf_model_add_joint(r->d, name, (tlbf_joint_type)t, parent, child, r->err);
    if (ji < 0)
        return ji;
    tlbf_joint_desc *j = &r->d->joints[ji];
    if ((rc = get_frame(r, v, "in_parent", &j->in_parent, path)) ||
        (rc = get_frame(r, v, "in_child", &j->in_child, path)) ||
        (rc = ref_coords(r, v, "coordinates", j->coords, &j->n_coords, 0, path)))
        return rc;
    for (int k = 0; k < j->n_coords; ++k) {
        tlbf_coordinate_desc *c = &r->d->coords[j->coords[k]];
        if (c->joint >= 0)
            return rfail(r, TLBF_EINVAL, "%s: coordinate '%s' already belongs to joint '%s'",
                         path, c->name, r->d->joints[c->joint].name);
        c->joint = ji;
    }
    if (t == TLBF_JOINT_CUSTOM) {
        if ((rc = read_axes(r, v, j, path)))
            return rc;
    } else if (json_object_get(v, "axes")) {
        return rfail(r, TLBF_EINVAL, "%s: only custom joints have 'axes'", path);
    }
    return TLBF_OK;
}

static int read_joints(rd *r, const json_t *root)
{
    const json_t *arr;
    int rc = get_array(r, root, "joints", &arr, "");
    if (rc)
        return rc;
    static const char *const keys[] = {"name", "type", "parent", "child", "in_parent",
                                       "in_child", "coordinates", "axes", NULL};
    if ((rc = for_each_element(r, arr, "joints", "name", keys, read_joint)))
        return rc;
    /* every coordinate has a joint; infer motion and range when not given */
    for (int c = 0; c < r->d->n_coords; ++c) {
        tlbf_coordinate_desc *cd = &r->d->coords[c];
        if (cd->joint < 0)
            return rfail(r, TLBF_EINVAL, "coordinates[%d] '%s': no joint lists it in its 'coordinates'",
                         c, cd->name);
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
        if (!r->coord_has_range[c]) {
            const double lim = cd->motion == TLBF_MOTION_TRANSLATIONAL ? 1.0 : pi;
            cd->range[0] = -lim;
            cd->range[1] = lim;
        }
    }
    return TLBF_OK;
}

static int read_coupling(rd *r, const json_t *v, const char *name, const char *path)
{
    int rc;
    int ci = tlbf_model_add_coupling(r->d, name, r->err);
    if (ci < 0)
        return ci;
    tlbf_coupling_desc *c = &r->d->couplings[ci];
    const json_t *dep = json_object_get(v, "dependent");
    if (!dep)
        return rfail(r, TLBF_EINVAL, "%s: missing 'dependent'", path);
    if ((rc = ref_coord_value(r, dep, &c->dependent, path, "dependent")) ||
        (rc = ref_coords(r, v, "independent", c->independent, &c->n_independent, 1, path)) ||
        (rc = get_bool(r, v, "active", &c->active, 1, path)))
        return rc;
    if (c->n_independent == 0)
        return rfail(r, TLBF_EINVAL, "%s: 'independent' lists no coordinate", path);
    if (!json_object_get(v, "function"))
        return rfail(r, TLBF_EINVAL, "%s: missing 'function'", path);
    if ((rc = read_function(r, json_object_get(v, "function"), c->n_independent, &c->function, path)))
        return rc;
    return TLBF_OK;
}

static int read_couplings(rd *r, const json_t *root)
{
    static const char *const keys[] = {"name", "dependent", "independent", "function", "active", NULL};
    return read_elements(r, root, "couplings", "name", keys, read_coupling);
}

static const char *const wrap_names[] = {"sphere", "cylinder", "ellipsoid", "torus"};

static int read_wrap_object(rd *r, const json_t *v, const char *name, const char *path)
{
    int rc;
    const char *type, *quadrant;
    if ((rc = get_str(r, v, "type", &type, 1, NULL, path)))
        return rc;
    const int t = name_index(type, wrap_names, 4);
    if (t < 0)
        return rfail(r, TLBF_EINVAL, "%s: unknown wrap object type '%s' (sphere, cylinder, ellipsoid, torus)",
                     path, type);
    int body;
    if ((rc = ref_body(r, v, "body", &body, path)))
        return rc;
    if (tlbf_model_find_wrap_object(r->d, name) >= 0)
        return rfail(r, TLBF_EINVAL, "%s: wrap object name '%s' used twice", path, name);
    int wi = tlbf_model_add_wrap_object(r->d, name, (tlbf_wrap_type)t, body, r->err);
    if (wi < 0)
        return wi;
    tlbf_wrap_object_desc *w = &r->d->wrap_objects[wi];
    if ((rc = get_vec(r, v, "translation", w->frame.translation, 3, 0, NULL, path)) ||
        (rc = get_vec(r, v, "rotation_xyz", w->frame.rotation_xyz, 3, 0, NULL, path)) ||
        (rc = get_bool(r, v, "active", &w->active, 1, path)) ||
        (rc = get_str(r, v, "quadrant", &quadrant, 0, "all", path)))
        return rc;
    if (strlen(quadrant) >= sizeof w->quadrant)
        return rfail(r, TLBF_EINVAL, "%s: quadrant '%s' (all, x, -x, y, -y, z, -z)", path, quadrant);
    memcpy(w->quadrant, quadrant, strlen(quadrant) + 1);
    switch (w->type) {
    case TLBF_WRAP_SPHERE: rc = get_num(r, v, "radius", &w->radius, 1, 0, path); break;
    case TLBF_WRAP_CYLINDER:
        if (!(rc = get_num(r, v, "radius", &w->radius, 1, 0, path)))
            rc = get_num(r, v, "length", &w->length, 1, 0, path);
        break;
    case TLBF_WRAP_ELLIPSOID: rc = get_vec(r, v, "radii", w->radii, 3, 1, NULL, path); break;
    case TLBF_WRAP_TORUS:
        if (!(rc = get_num(r, v, "inner_radius", &w->inner_radius, 1, 0, path)))
            rc = get_num(r, v, "outer_radius", &w->outer_radius, 1, 0, path);
        break;
    }
    if (rc)
        return rc;
    return TLBF_OK;
}

static int read_wrap_objects(rd *r, const json_t *root)
{
    static const char *const keys[] = {"name", "type", "body", "translation", "rotation_xyz",
                                       "radius", "length", "radii", "inner_radius", "outer_radius",
                                       "quadrant", "active", NULL};
    return read_elements(r, root, "wrap_objects", "name", keys, read_wrap_object);
}

static const char *const point_names[] = {"fixed", "conditional", "moving"};

static int read_point(rd *r, const json_t *v, tlbf_muscle_desc *m, const char *mpath, size_t i)
{
    char path[512];
    snprintf(path, sizeof path, "%.300s: path_points[%zu]", mpath, i);
    const char *name, *type;
    int rc;
    if ((rc = need_object(r, v, path)) || (rc = get_str(r, v, "name", &name, 0, "", path)) ||
        (rc = get_str(r, v, "type", &type, 0, "fixed", path)))
        return rc;
    if (name[0])
        snprintf(path, sizeof path, "%.300s: path_points[%zu] '%.100s'", mpath, i, name);
    const int t = name_index(type, point_names, 3);
    if (t < 0)
        return rfail(r, TLBF_EINVAL, "%s: unknown path point type '%s' (fixed, conditional, moving)", path, type);
    static const char *const kf[] = {"name", "type", "body", "location", NULL};
    static const char *const kc[] = {"name", "type", "body", "location", "coordinate", "range", NULL};
    static const char *const km[] = {"name", "type", "body", "location", "x", "y", "z", NULL};
    if ((rc = check_keys(r, v, t == 0 ? kf : t == 1 ? kc : km, path)))
        return rc;
    int body;
    if ((rc = ref_body(r, v, "body", &body, path)))
        return rc;
    int pi_ = tlbf_muscle_add_point(m, name, (tlbf_path_point_type)t, body, r->err);
    if (pi_ < 0)
        return pi_;
    tlbf_path_point_desc *p = &m->points[pi_];
    if ((rc = get_vec(r, v, "location", p->location, 3, t != TLBF_POINT_MOVING, NULL, path)))
        return rc;
    if (t == TLBF_POINT_CONDITIONAL) {
        const json_t *cv = json_object_get(v, "coordinate");
        if (!cv)
            return rfail(r, TLBF_EINVAL, "%s: missing 'coordinate'", path);
        if ((rc = ref_coord_value(r, cv, &p->coordinate, path, "coordinate")) ||
            (rc = get_vec(r, v, "range", p->range, 2, 1, NULL, path)))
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
                    return rfail(r, rc, "%s: %s", apath, e.message);
                continue;
            }
            if ((rc = need_object(r, av, apath)) || (rc = check_keys(r, av, ka, apath)))
                return rc;
            const json_t *cv = json_object_get(av, "coordinate");
            if (cv && !json_is_null(cv) &&
                (rc = ref_coord_value(r, cv, &p->moving_coordinate[a], apath, "coordinate")))
                return rc;
            const json_t *fv = json_object_get(av, "function");
            if (!fv)
                return rfail(r, TLBF_EINVAL, "%s: missing 'function'", apath);
            if ((rc = read_function(r, fv, p->moving_coordinate[a] >= 0 ? 1 : 0, &p->moving_function[a], apath)))
                return rc;
        }
    }
    return TLBF_OK;
}

static int read_muscle(rd *r, const json_t *v, const char *name, const char *path)
{
    int rc;
    const char *cls;
    if ((rc = get_str(r, v, "class", &cls, 1, NULL, path)))
        return rc;
    if (tlbf_model_find_muscle(r->d, name) >= 0)
        return rfail(r, TLBF_EINVAL, "%s: muscle name '%s' used twice", path, name);
    int mi = tlbf_model_add_muscle(r->d, name, cls, r->err);
    if (mi < 0)
        return mi;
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
        if ((rc = need_object(r, params, pp)))
            return rc;
        const char *key;
        json_t *pv;
        json_object_foreach((json_t *)params, key, pv) {
            double value;
            if ((rc = as_number(r, pv, &value, pp, key)))
                return rc;
            if ((rc = tlbf_muscle_add_param(m, key, value, r->err)) < 0)
                return rc;
        }
    }
    const json_t *pts;
    if ((rc = get_array(r, v, "path_points", &pts, "")))
        return rc;
    size_t k;
    const json_t *pv;
    json_array_foreach(pts, k, pv)
        if ((rc = read_point(r, pv, m, path, k)))
            return rc;
    const json_t *wraps;
    if ((rc = get_array(r, v, "path_wraps", &wraps, "")))
        return rc;
    static const char *const wk[] = {"wrap_object", "method", "range", NULL};
    json_array_foreach(wraps, k, pv) {
        char wp[400];
        snprintf(wp, sizeof wp, "%s: path_wraps[%zu]", path, k);
        const char *obj, *method;
        double range[2];
        const double all[2] = {-1, -1};
        if ((rc = need_object(r, pv, wp)) || (rc = check_keys(r, pv, wk, wp)) ||
            (rc = get_str(r, pv, "wrap_object", &obj, 1, NULL, wp)) ||
            (rc = get_str(r, pv, "method", &method, 0, "", wp)) ||
            (rc = get_vec(r, pv, "range", range, 2, 0, all, wp)))
            return rc;
        const int wo = tlbf_model_find_wrap_object(r->d, obj);
        if (wo < 0)
            return rfail(r, TLBF_EINVAL, "%s: wrap_object '%s' is not a wrap object of the model", wp, obj);
        if (range[0] != floor(range[0]) || range[1] != floor(range[1]) ||
            fabs(range[0]) > 1e6 || fabs(range[1]) > 1e6)
            return rfail(r, TLBF_EINVAL, "%s: 'range' must be two integers (1-based point indices, or -1 -1)", wp);
        if ((rc = tlbf_muscle_add_wrap(m, wo, method, (int)range[0], (int)range[1], r->err)) < 0)
            return rc;
    }
    return TLBF_OK;
}

static int read_muscles(rd *r, const json_t *root)
{
    static const char *const keys[] = {"name", "class", "max_isometric_force", "optimal_fiber_length",
                                       "tendon_slack_length", "pennation_angle",
                                       "max_contraction_velocity", "parameters", "path_points",
                                       "path_wraps", NULL};
    return read_elements(r, root, "muscles", "name", keys, read_muscle);
}

static int read_mesh(rd *r, const json_t *v, const char *file, const char *path)
{
    int rc, body;
    if ((rc = ref_body(r, v, "body", &body, path)))
        return rc;
    int mi = tlbf_model_add_mesh(r->d, file, body, r->err);
    if (mi < 0)
        return mi;
    tlbf_mesh_desc *m = &r->d->meshes[mi];
    const double ones[3] = {1, 1, 1};
    if ((rc = get_vec(r, v, "scale", m->scale, 3, 0, ones, path)) ||
        (rc = get_vec(r, v, "translation", m->offset.translation, 3, 0, NULL, path)) ||
        (rc = get_vec(r, v, "rotation_xyz", m->offset.rotation_xyz, 3, 0, NULL, path)))
        return rc;
    return TLBF_OK;
}

static int read_meshes(rd *r, const json_t *root)
{
    static const char *const keys[] = {"file", "body", "scale", "translation", "rotation_xyz", NULL};
    return read_elements(r, root, "meshes", "file", keys, read_mesh);
}

/* Metadata: an object of strings; entries of `shared` first, then the model's
 * own (replacing a shared entry of the same key in place). */
static int read_metadata(rd *r, const json_t *meta, const char *path)
{
    if (!meta)
        return TLBF_OK;
    int rc = need_object(r, meta, path);
    if (rc)
        return rc;
    const char *key;
    json_t *v;
    json_object_foreach((json_t *)meta, key, v) {
        if (!json_is_string(v)) {
            char got[80];
            describe(v, got, sizeof got);
            return rfail(r, TLBF_EINVAL, "%s: '%s' must be a string, not %s", path, key, got);
        }
        int found = -1;
        for (int i = 0; i < r->d->n_metadata; ++i)
            if (strcmp(r->d->metadata_keys[i], key) == 0)
                found = i;
        if (found >= 0) {
            size_t n = strlen(json_string_value(v)) + 1;
            char *s = malloc(n);
            if (!s)
                return rfail(r, TLBF_ENOMEM, "out of memory");
            memcpy(s, json_string_value(v), n);
            free(r->d->metadata_values[found]);
            r->d->metadata_values[found] = s;
        } else if ((rc = tlbf_model_add_metadata(r->d, key, json_string_value(v), r->err)) < 0) {
            return rc;
        }
    }
    return TLBF_OK;
}

static const char *const model_keys[] = {"format", "name", "ground", "gravity", "metadata",
                                         "bodies", "joints", "coordinates", "couplings",
                                         "wrap_objects", "muscles", "meshes", NULL};

/* One model object (a variant already merged with its base). */
static int read_model(rd *r, const json_t *m, const json_t *shared_meta, const char *default_name)
{
    int rc = need_object(r, m, "the model");
    if (rc)
        return rc;
    if ((rc = check_keys(r, m, model_keys, "model")))
        return rc;
    const char *name, *ground, *format;
    if ((rc = get_str(r, m, "format", &format, 0, NULL, "model")) ||
        (rc = get_str(r, m, "name", &name, 0, default_name, "model")) ||
        (rc = get_str(r, m, "ground", &ground, 0, "ground", "model")))
        return rc;
    if (format && strcmp(format, "tlbf-model-1") != 0)
        return rfail(r, TLBF_EUNSUPPORTED, "format '%s' is not supported (this reader knows tlbf-model-1)", format);
    if ((rc = tlbf_model_desc_init(r->d, name ? name : "", r->err)))
        return rc;
    free(r->d->source);
    size_t sl = strlen(r->source) + 1;
    r->d->source = malloc(sl);
    if (!r->d->source)
        return rfail(r, TLBF_ENOMEM, "out of memory");
    memcpy(r->d->source, r->source, sl);
    if (strcmp(ground, "ground") != 0) {
        size_t n = strlen(ground) + 1;
        char *g = malloc(n);
        if (!g)
            return rfail(r, TLBF_ENOMEM, "out of memory");
        memcpy(g, ground, n);
        free(r->d->bodies[0].name);
        r->d->bodies[0].name = g;
    }
    const double g0[3] = {0, -9.80665, 0};
    if ((rc = get_vec(r, m, "gravity", r->d->gravity, 3, 0, g0, "model")) ||
        (rc = read_metadata(r, shared_meta, "metadata")) ||
        (rc = read_metadata(r, json_object_get(m, "metadata"), "metadata")) ||
        (rc = read_bodies(r, m)) || (rc = read_coordinates(r, m)) || (rc = read_joints(r, m)) ||
        (rc = read_couplings(r, m)) || (rc = read_wrap_objects(r, m)) || (rc = read_muscles(r, m)) ||
        (rc = read_meshes(r, m)))
        return rc;
    return TLBF_OK;
}

/* The merged object of variant `name`: its base's (recursively), with each of
 * the variant's top-level keys replacing the base's, and metadata merged by
 * key. Returns a new reference or NULL with the error set. */
static json_t *resolve_variant(rd *r, const json_t *variants, const char *name, int depth)
{
    const json_t *v = json_object_get(variants, name);
    if (!v) {
        rfail(r, TLBF_EINVAL, "no variant '%s'", name);
        return NULL;
    }
    if (!json_is_object(v)) {
        rfail(r, TLBF_EINVAL, "variants: '%s' must be an object", name);
        return NULL;
    }
    if (depth > (int)json_object_size(variants)) {
        rfail(r, TLBF_EINVAL, "variants: the 'base' chain of '%s' is cyclic", name);
        return NULL;
    }
    const json_t *bv = json_object_get(v, "base");
    json_t *out;
    if (bv) {
        if (!json_is_string(bv)) {
            rfail(r, TLBF_EINVAL, "variants: '%s': 'base' must be the name of another variant", name);
            return NULL;
        }
        out = resolve_variant(r, variants, json_string_value(bv), depth + 1);
        if (!out)
            return NULL;
    } else {
        out = json_object();
        if (!out) {
            rfail(r, TLBF_ENOMEM, "out of memory");
            return NULL;
        }
    }
    const char *key;
    json_t *val;
    json_object_foreach((json_t *)v, key, val) {
        if (strcmp(key, "base") == 0)
            continue;
        int rc;
        json_t *old = json_object_get(out, key);
        if (strcmp(key, "metadata") == 0 && json_is_object(old) && json_is_object(val)) {
            json_t *merged = json_deep_copy(old);
            rc = !merged || json_object_update(merged, val) || json_object_set_new(out, key, merged);
        } else {
            rc = json_object_set(out, key, val);
        }
        if (rc) {
            json_decref(out);
            rfail(r, TLBF_ENOMEM, "out of memory");
            return NULL;
        }
    }
    return out;
}

static int parse_text(const char *text, size_t len, const char *source, json_t **root, tlbf_error *err)
{
    json_error_t je;
    *root = json_loadb(text, len, JSON_REJECT_DUPLICATES | JSON_DECODE_INT_AS_REAL, &je);
    if (!*root) {
        if (je.line > 0)
            return tlbf_error_set(err, TLBF_EPARSE, "%.400s:%d:%d: %.500s", source, je.line, je.column, je.text);
        return tlbf_error_set(err, TLBF_EPARSE, "%.400s: %.500s", source, je.text);
    }
    if (!json_is_object(*root)) {
        json_decref(*root);
        *root = NULL;
        return tlbf_error_set(err, TLBF_EPARSE, "%.400s: the top level must be a JSON object", source);
    }
    return TLBF_OK;
}

/* Rewrite every "bodies[N]" (N >= 1) in msg as "bodies[N-1]". */
static void renumber_bodies(char *msg, size_t size)
{
    char out[TLBF_ERROR_MESSAGE_SIZE];
    size_t o = 0;
    const char *p = msg;
    while (*p && o + 1 < sizeof out) {
        if (strncmp(p, "bodies[", 7) == 0 && isdigit((unsigned char)p[7])) {
            char *end;
            long n = strtol(p + 7, &end, 10);
            if (*end == ']' && n >= 1) {
                int w = snprintf(out + o, sizeof out - o, "bodies[%ld]", n - 1);
                if (w < 0 || (size_t)w >= sizeof out - o)
                    break;
                o += (size_t)w;
                p = end + 1;
                continue;
            }
        }
        out[o++] = *p++;
    }
    out[o] = '\0';
    if (o >= size)
        o = size - 1;
    memcpy(msg, out, o);
    msg[o] = '\0';
}

static int read_root(const json_t *root, const char *source, const char *variant,
                     tlbf_model_desc *d, tlbf_error *err)
{
    rd r;
    memset(&r, 0, sizeof r);
    r.source = source;
    r.d = d;
    r.err = err;
    memset(d, 0, sizeof *d);
    const json_t *variants = json_object_get(root, "variants");
    int rc;
    if (!variants) {
        if (variant && variant[0]) {
            rc = rfail(&r, TLBF_EINVAL, "variant '%s' requested, but the file has no variants", variant);
        } else {
            rc = read_model(&r, root, NULL, NULL);
        }
    } else {
        static const char *const top[] = {"format", "variants", "default_variant", "metadata", NULL};
        const char *def = NULL, *format = NULL;
        if ((rc = need_object(&r, variants, "variants")) || (rc = check_keys(&r, root, top, "top level")) ||
            (rc = get_str(&r, root, "default_variant", &def, 0, NULL, "top level")) ||
            (rc = get_str(&r, root, "format", &format, 0, NULL, "top level")))
            goto done;
        if (format && strcmp(format, "tlbf-model-1") != 0) {
            rc = rfail(&r, TLBF_EUNSUPPORTED, "format '%s' is not supported (this reader knows tlbf-model-1)", format);
            goto done;
        }
        if (json_object_size(variants) == 0) {
            rc = rfail(&r, TLBF_EINVAL, "'variants' is empty");
            goto done;
        }
        const char *pick = variant && variant[0] ? variant : def;
        if (!pick) {
            if (json_object_size(variants) == 1) {
                void *it = json_object_iter((json_t *)variants);
                pick = json_object_iter_key(it);
            } else {
                rc = rfail(&r, TLBF_EINVAL, "the file has %zu variants and no 'default_variant': choose one",
                           json_object_size(variants));
                goto done;
            }
        }
        if (def && !json_object_get(variants, def)) {
            rc = rfail(&r, TLBF_EINVAL, "default_variant '%s' is not one of the variants", def);
            goto done;
        }
        if (!json_object_get(variants, pick)) {
            char list[400] = "";
            size_t len = 0;
            const char *key;
            json_t *val;
            json_object_foreach((json_t *)variants, key, val) {
                (void)val;
                int w = snprintf(list + len, sizeof list - len, "%s%s", len ? ", " : "", key);
                if (w < 0 || (size_t)w >= sizeof list - len)
                    break;
                len += (size_t)w;
            }
            rc = rfail(&r, TLBF_EINVAL, "no variant '%s' (the file has: %s)", pick, list);
            goto done;
        }
        json_t *merged = resolve_variant(&r, variants, pick, 0);
        if (!merged) {
            rc = err ? err->code : TLBF_EINVAL;
            goto done;
        }
        snprintf(r.prefix, sizeof r.prefix, "variant '%.100s': ", pick);
        rc = read_model(&r, merged, json_object_get(root, "metadata"), pick);
        json_decref(merged);
    }
done:
    free(r.coord_has_range);
    free(r.coord_has_motion);
    if (rc == TLBF_OK) {
        /* zero-mass moving bodies are for the compiler to judge (tlbf_system) */
        rc = tlbf_model_desc_validate_ex(d, TLBF_VALIDATE_KINEMATIC, err);
        if (rc && err) {
            /* validation counts the implicit ground as bodies[0]: give the
             * index in the file's "bodies" array instead */
            renumber_bodies(err->message, sizeof err->message);
            /* validation names the source already; add the variant */
            if (r.prefix[0]) {
                char msg[TLBF_ERROR_MESSAGE_SIZE];
                memcpy(msg, err->message, sizeof msg);
                size_t sl = strlen(source);
                if (strncmp(msg, source, sl) == 0 && msg[sl] == ':')
                    tlbf_error_set(err, rc, "%.300s: %.150s%.560s", source, r.prefix, msg + sl + 2);
            }
        }
    }
    if (rc != TLBF_OK)
        tlbf_model_desc_free(d);
    return rc;
}

static int slurp(const char *path, char **text, size_t *len, tlbf_error *err)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return tlbf_error_set(err, TLBF_EIO, "%s: cannot open: %s", path, strerror(errno));
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap);
    while (buf) {
        size_t got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (n < cap)
            break;
        char *nb = realloc(buf, cap * 2);
        if (!nb) {
            free(buf);
            buf = NULL;
            break;
        }
        buf = nb;
        cap *= 2;
    }
    const int bad = ferror(f);
    fclose(f);
    if (!buf)
        return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", path);
    if (bad) {
        free(buf);
        return tlbf_error_set(err, TLBF_EIO, "%s: read error", path);
    }
    *text = buf;
    *len = n;
    return TLBF_OK;
}

int tlbf_model_read_json_string(const char *text, const char *source_name, const char *variant,
                                tlbf_model_desc *d, tlbf_error *err)
{
    if (!text || !d)
        return tlbf_error_set(err, TLBF_EINVAL, "model JSON: NULL argument");
    const char *src = source_name && source_name[0] ? source_name : "(string)";
    json_t *root;
    int rc = parse_text(text, strlen(text), src, &root, err);
    if (rc) {
        memset(d, 0, sizeof *d);
        return rc;
    }
    rc = read_root(root, src, variant, d, err);
    json_decref(root);
    return rc;
}

int tlbf_model_read_json(const char *path, const char *variant, tlbf_model_desc *d, tlbf_error *err)
{
    if (!path || !d)
        return tlbf_error_set(err, TLBF_EINVAL, "model JSON: NULL argument");
    memset(d, 0, sizeof *d);
    char *text;
    size_t len;
    int rc = slurp(path, &text, &len, err);
    if (rc)
        return rc;
    json_t *root;
    rc = parse_text(text, len, path, &root, err);
    free(text);
    if (rc)
        return rc;
    rc = read_root(root, path, variant, d, err);
    json_decref(root);
    return rc;
}

int tlbf_model_json_variants(const char *path, char ***names, int *count, tlbf_error *err)
{
    if (!path || !names || !count)
        return tlbf_error_set(err, TLBF_EINVAL, "model JSON: NULL argument");
    *names = NULL;
    *count = 0;
    char *text;
    size_t len;
    int rc = slurp(path, &text, &len, err);
    if (rc)
        return rc;
    json_t *root;
    rc = parse_text(text, len, path, &root, err);
    free(text);
    if (rc)
        return rc;
    const json_t *variants = json_object_get(root, "variants");
    if (variants && !json_is_object(variants)) {
        json_decref(root);
        return tlbf_error_set(err, TLBF_EINVAL, "%s: 'variants' must be an object", path);
    }
    const size_t n = variants ? json_object_size(variants) : 0;
    if (n > 0) {
        char **out = calloc(n, sizeof *out);
        if (!out) {
            json_decref(root);
            return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", path);
        }
        int k = 0;
        const char *key;
        json_t *val;
        json_object_foreach((json_t *)variants, key, val) {
            (void)val;
            size_t kl = strlen(key) + 1;
            out[k] = malloc(kl);
            if (!out[k]) {
                for (int i = 0; i < k; ++i)
                    free(out[i]);
                free(out);
                json_decref(root);
                return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", path);
            }
            memcpy(out[k++], key, kl);
        }
        *names = out;
        *count = k;
    }
    json_decref(root);
    return TLBF_OK;
}

/* ================================================================ writer */

typedef struct wr {
    const tlbf_model_desc *d;
    tlbf_error *err;
    int rc;
} wr;

static json_t *wfail(wr *w, int code, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static json_t *wfail(wr *w, int code, const char *fmt, ...)
{
    if (w->rc == TLBF_OK) {
        char msg[TLBF_ERROR_MESSAGE_SIZE];
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(msg, sizeof msg, fmt, ap);
        va_end(ap);
        w->rc = tlbf_error_set(w->err, code, "model JSON writer: %.900s", msg);
    }
    return NULL;
}

/* Attach value (stealing the reference) unless an error happened already. */
static void put(wr *w, json_t *obj, const char *key, json_t *value)
{
    if (w->rc != TLBF_OK) {
        json_decref(value);
        return;
    }
    if (!value || json_object_set_new(obj, key, value)) {
        if (w->rc == TLBF_OK)
            wfail(w, TLBF_ENOMEM, "out of memory at '%s'", key);
    }
}

static void append(wr *w, json_t *arr, json_t *value)
{
    if (w->rc != TLBF_OK) {
        json_decref(value);
        return;
    }
    if (!value || json_array_append_new(arr, value))
        wfail(w, TLBF_ENOMEM, "out of memory");
}

static json_t *num(wr *w, double v, const char *what)
{
    if (!isfinite(v))
        return wfail(w, TLBF_ENUMERIC, "%s is %g: JSON cannot hold non-finite numbers", what, v);
    return json_real(v);
}

static json_t *nums(wr *w, const double *v, int n, const char *what)
{
    json_t *a = json_array();
    if (!a)
        return wfail(w, TLBF_ENOMEM, "out of memory");
    for (int i = 0; i < n; ++i)
        append(w, a, num(w, v[i], what));
    return a;
}

static json_t *str(wr *w, const char *s)
{
    json_t *v = json_string(s ? s : "");
    if (!v)
        return wfail(w, TLBF_ENOMEM, "string '%.40s' is not valid UTF-8 or memory ran out", s ? s : "");
    return v;
}

static const char *body_name(wr *w, int b, const char *what)
{
    if (b < 0 || b >= w->d->n_bodies) {
        wfail(w, TLBF_EINVAL, "%s: body index %d does not exist", what, b);
        return "";
    }
    return w->d->bodies[b].name;
}

static const char *coord_name(wr *w, int c, const char *what)
{
    if (c < 0 || c >= w->d->n_coords) {
        wfail(w, TLBF_EINVAL, "%s: coordinate index %d does not exist", what, c);
        return "";
    }
    return w->d->coords[c].name;
}

static json_t *coord_list(wr *w, const int *c, int n, const char *what)
{
    json_t *a = json_array();
    if (!a)
        return wfail(w, TLBF_ENOMEM, "out of memory");
    for (int i = 0; i < n; ++i)
        append(w, a, str(w, coord_name(w, c[i], what)));
    return a;
}

static json_t *frame(wr *w, const tlbf_frame_desc *f, const char *what)
{
    json_t *o = json_object();
    if (!o)
        return wfail(w, TLBF_ENOMEM, "out of memory");
    put(w, o, "translation", nums(w, f->translation, 3, what));
    put(w, o, "rotation_xyz", nums(w, f->rotation_xyz, 3, what));
    return o;
}

static json_t *function(wr *w, const tlbf_function *f, int n_args, const char *what)
{
    const char *t = fn_type_name(f->type);
    if (!t)
        return wfail(w, TLBF_EINVAL, "%s: unknown function type %d", what, (int)f->type);
    json_t *o = json_object();
    if (!o)
        return wfail(w, TLBF_ENOMEM, "out of memory");
    put(w, o, "type", str(w, t));
    switch (f->type) {
    case TLBF_FN_CONSTANT:
        if (f->n < 1 || !f->c)
            return json_decref(o), wfail(w, TLBF_EINVAL, "%s: constant function without a value", what);
        put(w, o, "value", num(w, f->c[0], what));
        if (f->n_args != n_args)
            put(w, o, "n_args", json_integer(f->n_args));
        break;
    case TLBF_FN_LINEAR:
    case TLBF_FN_POLYNOMIAL:
        if (f->n < 1 || !f->c)
            return json_decref(o), wfail(w, TLBF_EINVAL, "%s: function without coefficients", what);
        put(w, o, "coefficients", nums(w, f->c, f->n, what));
        break;
    default:
        if (f->n < 1 || !f->x || !f->y)
            return json_decref(o), wfail(w, TLBF_EINVAL, "%s: spline without knots", what);
        put(w, o, "x", nums(w, f->x, f->n, what));
        put(w, o, "y", nums(w, f->y, f->n, what));
        break;
    }
    if (memcmp(&f->scale, &(double){1.0}, sizeof f->scale) != 0)
        put(w, o, "scale", num(w, f->scale, what));
    return o;
}

/* A new array as member `key` of obj. */
static json_t *member_array(wr *w, json_t *obj, const char *key)
{
    json_t *arr = json_array();
    put(w, obj, key, arr);
    return arr;
}

/* A new object appended to arr for element i of the model's `key` array,
 * with `what` naming it in messages ("joints[2] 'elbow'"). */
static json_t *add_element(wr *w, json_t *arr, const char *key, int i, const char *name, char *what,
                           size_t size)
{
    snprintf(what, size, "%s[%d] '%.200s'", key, i, name ? name : "");
    json_t *o = json_object();
    append(w, arr, o);
    return o;
}

static json_t *write_model(wr *w)
{
    const tlbf_model_desc *d = w->d;
    json_t *root = json_object();
    if (!root)
        return wfail(w, TLBF_ENOMEM, "out of memory");
    char what[300];
    put(w, root, "format", str(w, "tlbf-model-1"));
    put(w, root, "name", str(w, d->name));
    if (d->n_bodies > 0 && strcmp(d->bodies[0].name ? d->bodies[0].name : "", "ground") != 0)
        put(w, root, "ground", str(w, d->bodies[0].name));
    put(w, root, "gravity", nums(w, d->gravity, 3, "gravity"));
    json_t *meta = json_object();
    put(w, root, "metadata", meta);
    for (int i = 0; w->rc == TLBF_OK && i < d->n_metadata; ++i) {
        const char *key = d->metadata_keys[i] ? d->metadata_keys[i] : "";
        if (json_object_get(meta, key))
            return json_decref(root), wfail(w, TLBF_EINVAL, "metadata key '%.100s' appears twice", key);
        put(w, meta, key, str(w, d->metadata_values[i]));
    }

    json_t *bodies = member_array(w, root, "bodies");
    for (int i = 1; w->rc == TLBF_OK && i < d->n_bodies; ++i) {
        const tlbf_body_desc *b = &d->bodies[i];
        json_t *o = add_element(w, bodies, "bodies", i, b->name, what, sizeof what);
        put(w, o, "name", str(w, b->name));
        put(w, o, "mass", num(w, b->mass, what));
        put(w, o, "mass_center", nums(w, b->mass_center, 3, what));
        put(w, o, "inertia", nums(w, b->inertia, 6, what));
    }

    json_t *coords = member_array(w, root, "coordinates");
    for (int i = 0; w->rc == TLBF_OK && i < d->n_coords; ++i) {
        const tlbf_coordinate_desc *c = &d->coords[i];
        json_t *o = add_element(w, coords, "coordinates", i, c->name, what, sizeof what);
        put(w, o, "name", str(w, c->name));
        if ((int)c->motion < 0 || c->motion > TLBF_MOTION_COUPLED)
            return json_decref(root), wfail(w, TLBF_EINVAL, "%s: unknown motion %d", what, (int)c->motion);
        put(w, o, "motion", str(w, motion_names[c->motion]));
        put(w, o, "range", nums(w, c->range, 2, what));
        put(w, o, "default_value", num(w, c->default_value, what));
        put(w, o, "default_speed", num(w, c->default_speed, what));
        put(w, o, "locked", json_boolean(c->locked));
        put(w, o, "clamped", json_boolean(c->clamped));
    }

    json_t *joints = member_array(w, root, "joints");
    for (int i = 0; w->rc == TLBF_OK && i < d->n_joints; ++i) {
        const tlbf_joint_desc *j = &d->joints[i];
        json_t *o = add_element(w, joints, "joints", i, j->name, what, sizeof what);
        if ((int)j->type < 0 || j->type >= TLBF_JOINT_TYPE_COUNT)
            return json_decref(root), wfail(w, TLBF_EINVAL, "%s: unknown joint type %d", what, (int)j->type);
        if (j->n_coords < 0 || j->n_coords > 6)
            return json_decref(root), wfail(w, TLBF_EINVAL, "%s: %d coordinates", what, j->n_coords);
        put(w, o, "name", str(w, j->name));
        put(w, o, "type", str(w, joint_names[j->type]));
        put(w, o, "parent", str(w, body_name(w, j->parent, what)));
        put(w, o, "child", str(w, body_name(w, j->child, what)));
        put(w, o, "in_parent", frame(w, &j->in_parent, what));
        put(w, o, "in_child", frame(w, &j->in_child, what));
        put(w, o, "coordinates", coord_list(w, j->coords, j->n_coords, what));
        if (j->type != TLBF_JOINT_CUSTOM)
            continue;
        json_t *axes = member_array(w, o, "axes");
        for (int s = 0; w->rc == TLBF_OK && s < 6; ++s) {
            const tlbf_axis_desc *ax = &j->axes[s];
            if (ax->n_coords < 0 || ax->n_coords > 6)
                return json_decref(root), wfail(w, TLBF_EINVAL, "%s: axis %d has %d coordinates", what, s, ax->n_coords);
            json_t *a = json_object();
            append(w, axes, a);
            put(w, a, "type", str(w, s < 3 ? "rotation" : "translation"));
            put(w, a, "axis", nums(w, ax->axis, 3, what));
            put(w, a, "coordinates", coord_list(w, ax->coords, ax->n_coords, what));
            put(w, a, "function", function(w, &ax->function, ax->n_coords, what));
        }
    }

    json_t *couplings = member_array(w, root, "couplings");
    for (int i = 0; w->rc == TLBF_OK && i < d->n_couplings; ++i) {
        const tlbf_coupling_desc *c = &d->couplings[i];
        json_t *o = add_element(w, couplings, "couplings", i, c->name, what, sizeof what);
        if (c->n_independent < 0 || c->n_independent > 6)
            return json_decref(root), wfail(w, TLBF_EINVAL, "%s: %d independents", what, c->n_independent);
        put(w, o, "name", str(w, c->name));
        put(w, o, "dependent", str(w, coord_name(w, c->dependent, what)));
        put(w, o, "independent", coord_list(w, c->independent, c->n_independent, what));
        put(w, o, "function", function(w, &c->function, c->n_independent, what));
        put(w, o, "active", json_boolean(c->active));
    }

    json_t *wraps = member_array(w, root, "wrap_objects");
    for (int i = 0; w->rc == TLBF_OK && i < d->n_wrap_objects; ++i) {
        const tlbf_wrap_object_desc *o_ = &d->wrap_objects[i];
        json_t *o = add_element(w, wraps, "wrap_objects", i, o_->name, what, sizeof what);
        if ((int)o_->type < 0 || o_->type > TLBF_WRAP_TORUS)
            return json_decref(root), wfail(w, TLBF_EINVAL, "%s: unknown type %d", what, (int)o_->type);
        put(w, o, "name", str(w, o_->name));
        put(w, o, "type", str(w, wrap_names[o_->type]));
        put(w, o, "body", str(w, body_name(w, o_->body, what)));
        put(w, o, "translation", nums(w, o_->frame.translation, 3, what));
        put(w, o, "rotation_xyz", nums(w, o_->frame.rotation_xyz, 3, what));
        switch (o_->type) {
        case TLBF_WRAP_SPHERE: put(w, o, "radius", num(w, o_->radius, what)); break;
        case TLBF_WRAP_CYLINDER:
            put(w, o, "radius", num(w, o_->radius, what));
            put(w, o, "length", num(w, o_->length, what));
            break;
        case TLBF_WRAP_ELLIPSOID: put(w, o, "radii", nums(w, o_->radii, 3, what)); break;
        case TLBF_WRAP_TORUS:
            put(w, o, "inner_radius", num(w, o_->inner_radius, what));
            put(w, o, "outer_radius", num(w, o_->outer_radius, what));
            break;
        }
        char q[sizeof o_->quadrant + 1];
        memcpy(q, o_->quadrant, sizeof o_->quadrant);
        q[sizeof o_->quadrant] = '\0';
        put(w, o, "quadrant", str(w, q));
        put(w, o, "active", json_boolean(o_->active));
    }

    json_t *muscles = member_array(w, root, "muscles");
    for (int i = 0; w->rc == TLBF_OK && i < d->n_muscles; ++i) {
        const tlbf_muscle_desc *m = &d->muscles[i];
        json_t *o = add_element(w, muscles, "muscles", i, m->name, what, sizeof what);
        put(w, o, "name", str(w, m->name));
        put(w, o, "class", str(w, m->class_name));
        put(w, o, "max_isometric_force", num(w, m->max_isometric_force, what));
        put(w, o, "optimal_fiber_length", num(w, m->optimal_fiber_length, what));
        put(w, o, "tendon_slack_length", num(w, m->tendon_slack_length, what));
        put(w, o, "pennation_angle", num(w, m->pennation_angle, what));
        put(w, o, "max_contraction_velocity", num(w, m->max_contraction_velocity, what));
        json_t *params = json_object();
        put(w, o, "parameters", params);
        for (int k = 0; w->rc == TLBF_OK && k < m->n_params; ++k) {
            if (json_object_get(params, m->params[k].name))
                return json_decref(root), wfail(w, TLBF_EINVAL, "%s: parameter '%s' twice", what, m->params[k].name);
            put(w, params, m->params[k].name, num(w, m->params[k].value, what));
        }
        json_t *pts = member_array(w, o, "path_points");
        for (int k = 0; w->rc == TLBF_OK && k < m->n_points; ++k) {
            const tlbf_path_point_desc *p = &m->points[k];
            if ((int)p->type < 0 || p->type > TLBF_POINT_MOVING)
                return json_decref(root), wfail(w, TLBF_EINVAL, "%s: point %d has unknown type", what, k);
            json_t *po = json_object();
            append(w, pts, po);
            put(w, po, "name", str(w, p->name));
            put(w, po, "type", str(w, point_names[p->type]));
            put(w, po, "body", str(w, body_name(w, p->body, what)));
            put(w, po, "location", nums(w, p->location, 3, what));
            if (p->type == TLBF_POINT_CONDITIONAL) {
                put(w, po, "coordinate", str(w, coord_name(w, p->coordinate, what)));
                put(w, po, "range", nums(w, p->range, 2, what));
            } else if (p->type == TLBF_POINT_MOVING) {
                for (int a = 0; a < 3; ++a) {
                    const char key[2] = {(char)('x' + a), '\0'};
                    json_t *ao = json_object();
                    put(w, po, key, ao);
                    const int q = p->moving_coordinate[a];
                    put(w, ao, "coordinate", q >= 0 ? str(w, coord_name(w, q, what)) : json_null());
                    put(w, ao, "function", function(w, &p->moving_function[a], q >= 0 ? 1 : 0, what));
                }
            }
        }
        json_t *pw = member_array(w, o, "path_wraps");
        for (int k = 0; w->rc == TLBF_OK && k < m->n_wraps; ++k) {
            const tlbf_path_wrap_desc *x = &m->wraps[k];
            if (x->wrap_object < 0 || x->wrap_object >= d->n_wrap_objects)
                return json_decref(root), wfail(w, TLBF_EINVAL, "%s: path wrap %d: no wrap object %d", what, k, x->wrap_object);
            json_t *wo = json_object();
            append(w, pw, wo);
            put(w, wo, "wrap_object", str(w, d->wrap_objects[x->wrap_object].name));
            put(w, wo, "method", str(w, x->method));
            json_t *range = member_array(w, wo, "range");
            append(w, range, json_integer(x->range[0]));
            append(w, range, json_integer(x->range[1]));
        }
    }

    json_t *meshes = member_array(w, root, "meshes");
    for (int i = 0; w->rc == TLBF_OK && i < d->n_meshes; ++i) {
        const tlbf_mesh_desc *m = &d->meshes[i];
        json_t *o = add_element(w, meshes, "meshes", i, m->file, what, sizeof what);
        put(w, o, "file", str(w, m->file));
        put(w, o, "body", str(w, body_name(w, m->frame_body, what)));
        put(w, o, "scale", nums(w, m->scale, 3, what));
        put(w, o, "translation", nums(w, m->offset.translation, 3, what));
        put(w, o, "rotation_xyz", nums(w, m->offset.rotation_xyz, 3, what));
    }
    if (w->rc != TLBF_OK) {
        json_decref(root);
        return NULL;
    }
    return root;
}

/* ------------------------------------------------------------- emitter */

/* The text layout is ours, not jansson's json_dumps: arrays of numbers and
 * strings stay on one line ("translation": [0, -0.2904, 0]) and every number
 * is the shortest of %.15g, %.16g, %.17g that reads back as the same double,
 * so converted files read like hand-written ones and still round-trip
 * exactly. Strings are escaped by jansson. */
typedef struct sbuf {
    char *p;
    size_t len, cap;
    int failed;
} sbuf;

static void sb_put(sbuf *b, const char *s, size_t n)
{
    if (b->failed)
        return;
    if (b->len + n + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 4096;
        while (b->len + n + 1 > cap)
            cap *= 2;
        char *p = realloc(b->p, cap);
        if (!p) {
            b->failed = 1;
            return;
        }
        b->p = p;
        b->cap = cap;
    }
    memcpy(b->p + b->len, s, n);
    b->len += n;
    b->p[b->len] = '\0';
}

static void sb_str(sbuf *b, const char *s) { sb_put(b, s, strlen(s)); }

static void sb_indent(sbuf *b, int n)
{
    static const char spaces[] = "                                                                ";
    while (n > 0) {
        int k = n < 64 ? n : 64;
        sb_put(b, spaces, (size_t)k);
        n -= k;
    }
}

/* Shortest decimal that strtod maps back to v (finite v). */
static void format_real(double v, char *buf, size_t size)
{
    tlbf_format_double(v, buf, size);
    /* keep it a JSON real: "2" -> "2.0", "-0" -> "-0.0" (sign kept) */
    if (!strpbrk(buf, ".eEn")) {
        size_t n = strlen(buf);
        if (n + 3 <= size)
            memcpy(buf + n, ".0", 3);
    }
}

static int is_scalar(const json_t *v) { return !json_is_object(v) && !json_is_array(v); }

static void emit(sbuf *b, const json_t *v, int indent)
{
    char num[64];
    switch (json_typeof(v)) {
    case JSON_OBJECT: {
        if (json_object_size(v) == 0) {
            sb_str(b, "{}");
            return;
        }
        sb_str(b, "{\n");
        const char *key;
        json_t *val;
        size_t i = 0, n = json_object_size(v);
        json_object_foreach((json_t *)v, key, val) {
            sb_indent(b, indent + 2);
            json_t *k = json_string(key);
            char *ks = k ? json_dumps(k, JSON_ENCODE_ANY) : NULL;
            json_decref(k);
            if (!ks) {
                b->failed = 1;
                return;
            }
            sb_str(b, ks);
            free(ks);
            sb_str(b, ": ");
            emit(b, val, indent + 2);
            sb_str(b, ++i < n ? ",\n" : "\n");
        }
        sb_indent(b, indent);
        sb_str(b, "}");
        return;
    }
    case JSON_ARRAY: {
        const size_t n = json_array_size(v);
        int flat = 1;
        for (size_t i = 0; i < n && flat; ++i)
            flat = is_scalar(json_array_get(v, i));
        sb_str(b, n == 0 ? "[" : flat ? "[" : "[\n");
        for (size_t i = 0; i < n; ++i) {
            if (!flat)
                sb_indent(b, indent + 2);
            emit(b, json_array_get(v, i), indent + 2);
            if (i + 1 < n)
                sb_str(b, flat ? ", " : ",\n");
            else if (!flat)
                sb_str(b, "\n");
        }
        if (!flat && n > 0)
            sb_indent(b, indent);
        sb_str(b, "]");
        return;
    }
    case JSON_STRING: {
        char *s = json_dumps(v, JSON_ENCODE_ANY);
        if (!s) {
            b->failed = 1;
            return;
        }
        sb_str(b, s);
        free(s);
        return;
    }
    case JSON_REAL:
        format_real(json_real_value(v), num, sizeof num);
        sb_str(b, num);
        return;
    case JSON_INTEGER:
        snprintf(num, sizeof num, "%" JSON_INTEGER_FORMAT, json_integer_value(v));
        sb_str(b, num);
        return;
    case JSON_TRUE: sb_str(b, "true"); return;
    case JSON_FALSE: sb_str(b, "false"); return;
    case JSON_NULL: sb_str(b, "null"); return;
    }
}

int tlbf_model_write_json_string(const tlbf_model_desc *d, char **text, tlbf_error *err)
{
    if (!d || !text)
        return tlbf_error_set(err, TLBF_EINVAL, "model JSON writer: NULL argument");
    *text = NULL;
    wr w = {d, err, TLBF_OK};
    json_t *root = write_model(&w);
    if (!root)
        return w.rc ? w.rc : tlbf_error_set(err, TLBF_ENOMEM, "model JSON writer: out of memory");
    sbuf b = {NULL, 0, 0, 0};
    emit(&b, root, 0);
    sb_str(&b, "\n");
    json_decref(root);
    if (b.failed || !b.p) {
        free(b.p);
        return tlbf_error_set(err, TLBF_ENOMEM, "model JSON writer: out of memory");
    }
    *text = b.p;
    return TLBF_OK;
}

int tlbf_model_write_json(const tlbf_model_desc *d, const char *path, tlbf_error *err)
{
    if (!path)
        return tlbf_error_set(err, TLBF_EINVAL, "model JSON writer: NULL path");
    char *text;
    int rc = tlbf_model_write_json_string(d, &text, err);
    if (rc)
        return rc;
    FILE *f = fopen(path, "wb");
    if (!f) {
        free(text);
        return tlbf_error_set(err, TLBF_EIO, "%s: cannot write: %s", path, strerror(errno));
    }
    const size_t n = strlen(text);
    const int bad = fwrite(text, 1, n, f) != n;
    free(text);
    if (fclose(f) != 0 || bad)
        return tlbf_error_set(err, TLBF_EIO, "%s: write failed", path);
    return TLBF_OK;
}

/* ============================================================== dispatch */

static int ends_with_ci(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);
    if (n < m)
        return 0;
    for (size_t i = 0; i < m; ++i)
        if (tolower((unsigned char)s[n - m + i]) != tolower((unsigned char)suffix[i]))
            return 0;
    return 1;
}

int tlbf_model_read(const char *path, const char *variant, const tlbf_osim_options *opt,
                    tlbf_model_desc *d, tlbf_notes *notes, tlbf_error *err)
{
    if (!path || !d)
        return tlbf_error_set(err, TLBF_EINVAL, "model: NULL argument");
    if (ends_with_ci(path, ".osim")) {
        if (variant && variant[0])
            return tlbf_error_set(err, TLBF_EINVAL, "%s: OpenSim files have no variants ('%s' requested)",
                                  path, variant);
        int rc = tlbf_model_read_osim(path, opt, d, notes, err);
        if (rc)
            return rc;
        /* the same structural checks as a native file gets */
        rc = tlbf_model_desc_validate_ex(d, TLBF_VALIDATE_KINEMATIC, err);
        if (rc)
            tlbf_model_desc_free(d);
        return rc;
    }
    return tlbf_model_read_json(path, variant, d, err);
}
