/* model_json_write.c - the native model format's writer
 * (docs/model-format.md): the description as a jansson tree, then our own
 * text layout. Each number is written as the shortest decimal (at most 17
 * digits) that reads back as the same double, so read -> write -> read is
 * exact. Elements refer to each other by name, as the reader expects. */
#include "model_json_common.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
        if (w->rc == TLBF_OK) wfail(w, TLBF_ENOMEM, "out of memory at '%s'", key);
    }
}

static void append(wr *w, json_t *arr, json_t *value)
{
    if (w->rc != TLBF_OK) {
        json_decref(value);
        return;
    }
    if (!value || json_array_append_new(arr, value)) wfail(w, TLBF_ENOMEM, "out of memory");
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
    if (!a) return wfail(w, TLBF_ENOMEM, "out of memory");
    for (int i = 0; i < n; ++i)
        append(w, a, num(w, v[i], what));
    return a;
}

static json_t *str(wr *w, const char *s)
{
    json_t *v = json_string(s ? s : "");
    if (!v)
        return wfail(w, TLBF_ENOMEM, "string '%.40s' is not valid UTF-8 or memory ran out",
                     s ? s : "");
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
    if (!a) return wfail(w, TLBF_ENOMEM, "out of memory");
    for (int i = 0; i < n; ++i)
        append(w, a, str(w, coord_name(w, c[i], what)));
    return a;
}

static json_t *frame(wr *w, const tlbf_frame_desc *f, const char *what)
{
    json_t *o = json_object();
    if (!o) return wfail(w, TLBF_ENOMEM, "out of memory");
    put(w, o, "translation", nums(w, f->translation, 3, what));
    put(w, o, "rotation_xyz", nums(w, f->rotation_xyz, 3, what));
    return o;
}

static json_t *function(wr *w, const tlbf_function *f, int n_args, const char *what)
{
    const char *t = mj_fn_type_name(f->type);
    if (!t) return wfail(w, TLBF_EINVAL, "%s: unknown function type %d", what, (int)f->type);
    json_t *o = json_object();
    if (!o) return wfail(w, TLBF_ENOMEM, "out of memory");
    put(w, o, "type", str(w, t));
    switch (f->type) {
    case TLBF_FN_CONSTANT:
        if (f->n < 1 || !f->c)
            return json_decref(o),
                   wfail(w, TLBF_EINVAL, "%s: constant function without a value", what);
        put(w, o, "value", num(w, f->c[0], what));
        if (f->n_args != n_args) put(w, o, "n_args", json_integer(f->n_args));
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

/* Each write_* below adds one array of the model to root; errors are kept
 * in w->rc (the first one wins), so a later call does nothing. */

static void write_bodies(wr *w, json_t *root)
{
    const tlbf_model_desc *d = w->d;
    char what[300];
    json_t *bodies = member_array(w, root, "bodies");
    for (int i = 1; w->rc == TLBF_OK && i < d->n_bodies; ++i) {
        const tlbf_body_desc *b = &d->bodies[i];
        json_t *o = add_element(w, bodies, "bodies", i, b->name, what, sizeof what);
        put(w, o, "name", str(w, b->name));
        put(w, o, "mass", num(w, b->mass, what));
        put(w, o, "mass_center", nums(w, b->mass_center, 3, what));
        put(w, o, "inertia", nums(w, b->inertia, 6, what));
    }
}

static void write_coordinates(wr *w, json_t *root)
{
    const tlbf_model_desc *d = w->d;
    char what[300];
    json_t *coords = member_array(w, root, "coordinates");
    for (int i = 0; w->rc == TLBF_OK && i < d->n_coords; ++i) {
        const tlbf_coordinate_desc *c = &d->coords[i];
        json_t *o = add_element(w, coords, "coordinates", i, c->name, what, sizeof what);
        put(w, o, "name", str(w, c->name));
        if ((int)c->motion < 0 || c->motion > TLBF_MOTION_COUPLED) {
            wfail(w, TLBF_EINVAL, "%s: unknown motion %d", what, (int)c->motion);
            return;
        }
        put(w, o, "motion", str(w, mj_motion_names[c->motion]));
        put(w, o, "range", nums(w, c->range, 2, what));
        put(w, o, "default_value", num(w, c->default_value, what));
        put(w, o, "default_speed", num(w, c->default_speed, what));
        put(w, o, "locked", json_boolean(c->locked));
        put(w, o, "clamped", json_boolean(c->clamped));
    }
}

/* The six axes of a custom joint, into joint object o. */
static void write_axes(wr *w, json_t *o, const tlbf_joint_desc *j, const char *what)
{
    json_t *axes = member_array(w, o, "axes");
    for (int s = 0; w->rc == TLBF_OK && s < 6; ++s) {
        const tlbf_axis_desc *ax = &j->axes[s];
        if (ax->n_coords < 0 || ax->n_coords > 6) {
            wfail(w, TLBF_EINVAL, "%s: axis %d has %d coordinates", what, s, ax->n_coords);
            return;
        }
        json_t *a = json_object();
        append(w, axes, a);
        put(w, a, "type", str(w, s < 3 ? "rotation" : "translation"));
        put(w, a, "axis", nums(w, ax->axis, 3, what));
        put(w, a, "coordinates", coord_list(w, ax->coords, ax->n_coords, what));
        put(w, a, "function", function(w, &ax->function, ax->n_coords, what));
    }
}

static void write_joints(wr *w, json_t *root)
{
    const tlbf_model_desc *d = w->d;
    char what[300];
    json_t *joints = member_array(w, root, "joints");
    for (int i = 0; w->rc == TLBF_OK && i < d->n_joints; ++i) {
        const tlbf_joint_desc *j = &d->joints[i];
        json_t *o = add_element(w, joints, "joints", i, j->name, what, sizeof what);
        const char *type = tlbf_joint_type_name(j->type);
        if (!type) {
            wfail(w, TLBF_EINVAL, "%s: unknown joint type %d", what, (int)j->type);
            return;
        }
        if (j->n_coords < 0 || j->n_coords > 6) {
            wfail(w, TLBF_EINVAL, "%s: %d coordinates", what, j->n_coords);
            return;
        }
        put(w, o, "name", str(w, j->name));
        put(w, o, "type", str(w, type));
        put(w, o, "parent", str(w, body_name(w, j->parent, what)));
        put(w, o, "child", str(w, body_name(w, j->child, what)));
        put(w, o, "in_parent", frame(w, &j->in_parent, what));
        put(w, o, "in_child", frame(w, &j->in_child, what));
        put(w, o, "coordinates", coord_list(w, j->coords, j->n_coords, what));
        if (j->type == TLBF_JOINT_CUSTOM) write_axes(w, o, j, what);
    }
}

static void write_couplings(wr *w, json_t *root)
{
    const tlbf_model_desc *d = w->d;
    char what[300];
    json_t *couplings = member_array(w, root, "couplings");
    for (int i = 0; w->rc == TLBF_OK && i < d->n_couplings; ++i) {
        const tlbf_coupling_desc *c = &d->couplings[i];
        json_t *o = add_element(w, couplings, "couplings", i, c->name, what, sizeof what);
        if (c->n_independent < 0 || c->n_independent > 6) {
            wfail(w, TLBF_EINVAL, "%s: %d independents", what, c->n_independent);
            return;
        }
        put(w, o, "name", str(w, c->name));
        put(w, o, "dependent", str(w, coord_name(w, c->dependent, what)));
        put(w, o, "independent", coord_list(w, c->independent, c->n_independent, what));
        put(w, o, "function", function(w, &c->function, c->n_independent, what));
        put(w, o, "active", json_boolean(c->active));
    }
}

static void write_wrap_objects(wr *w, json_t *root)
{
    const tlbf_model_desc *d = w->d;
    char what[300];
    json_t *wraps = member_array(w, root, "wrap_objects");
    for (int i = 0; w->rc == TLBF_OK && i < d->n_wrap_objects; ++i) {
        const tlbf_wrap_object_desc *o_ = &d->wrap_objects[i];
        json_t *o = add_element(w, wraps, "wrap_objects", i, o_->name, what, sizeof what);
        if ((int)o_->type < 0 || o_->type > TLBF_WRAP_TORUS) {
            wfail(w, TLBF_EINVAL, "%s: unknown type %d", what, (int)o_->type);
            return;
        }
        put(w, o, "name", str(w, o_->name));
        put(w, o, "type", str(w, mj_wrap_names[o_->type]));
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
}

/* Path point k of a muscle, appended to pts. */
static void write_point(wr *w, json_t *pts, const tlbf_path_point_desc *p, int k, const char *what)
{
    if ((int)p->type < 0 || p->type > TLBF_POINT_MOVING) {
        wfail(w, TLBF_EINVAL, "%s: point %d has unknown type", what, k);
        return;
    }
    json_t *po = json_object();
    append(w, pts, po);
    put(w, po, "name", str(w, p->name));
    put(w, po, "type", str(w, mj_point_names[p->type]));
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

/* Parameters, path points and path wraps of muscle m into object o. */
static void write_muscle_path(wr *w, json_t *o, const tlbf_muscle_desc *m, const char *what)
{
    const tlbf_model_desc *d = w->d;
    json_t *params = json_object();
    put(w, o, "parameters", params);
    for (int k = 0; w->rc == TLBF_OK && k < m->n_params; ++k) {
        if (json_object_get(params, m->params[k].name)) {
            wfail(w, TLBF_EINVAL, "%s: parameter '%s' twice", what, m->params[k].name);
            return;
        }
        put(w, params, m->params[k].name, num(w, m->params[k].value, what));
    }
    json_t *pts = member_array(w, o, "path_points");
    for (int k = 0; w->rc == TLBF_OK && k < m->n_points; ++k)
        write_point(w, pts, &m->points[k], k, what);
    json_t *pw = member_array(w, o, "path_wraps");
    for (int k = 0; w->rc == TLBF_OK && k < m->n_wraps; ++k) {
        const tlbf_path_wrap_desc *x = &m->wraps[k];
        if (x->wrap_object < 0 || x->wrap_object >= d->n_wrap_objects) {
            wfail(w, TLBF_EINVAL, "%s: path wrap %d: no wrap object %d", what, k, x->wrap_object);
            return;
        }
        json_t *wo = json_object();
        append(w, pw, wo);
        put(w, wo, "wrap_object", str(w, d->wrap_objects[x->wrap_object].name));
        put(w, wo, "method", str(w, x->method));
        json_t *range = member_array(w, wo, "range");
        append(w, range, json_integer(x->range[0]));
        append(w, range, json_integer(x->range[1]));
    }
}

static void write_muscles(wr *w, json_t *root)
{
    const tlbf_model_desc *d = w->d;
    char what[300];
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
        write_muscle_path(w, o, m, what);
        json_t *curves = NULL;
        for (int k = 0; w->rc == TLBF_OK && k < TLBF_MUSCLE_CURVE_COUNT; ++k) {
            int has;
            const tlbf_function *f = tlbf_muscle_curve_const(m, k, &has);
            if (!has) continue;
            if (!curves) put(w, o, "curves", curves = json_object());
            put(w, curves, tlbf_muscle_curve_name(k), function(w, f, 1, what));
        }
    }
}

static void write_meshes(wr *w, json_t *root)
{
    const tlbf_model_desc *d = w->d;
    char what[300];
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
}

static json_t *write_model(wr *w)
{
    const tlbf_model_desc *d = w->d;
    json_t *root = json_object();
    if (!root) return wfail(w, TLBF_ENOMEM, "out of memory");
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
            return json_decref(root),
                   wfail(w, TLBF_EINVAL, "metadata key '%.100s' appears twice", key);
        put(w, meta, key, str(w, d->metadata_values[i]));
    }
    write_bodies(w, root);
    write_coordinates(w, root);
    write_joints(w, root);
    write_couplings(w, root);
    write_wrap_objects(w, root);
    write_muscles(w, root);
    write_meshes(w, root);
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
    if (b->failed) return;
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

static void sb_str(sbuf *b, const char *s)
{
    sb_put(b, s, strlen(s));
}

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
        if (n + 3 <= size) memcpy(buf + n, ".0", 3);
    }
}

static int is_scalar(const json_t *v)
{
    return !json_is_object(v) && !json_is_array(v);
}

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
        json_object_foreach((json_t *)v, key, val)
        {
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
            if (!flat) sb_indent(b, indent + 2);
            emit(b, json_array_get(v, i), indent + 2);
            if (i + 1 < n)
                sb_str(b, flat ? ", " : ",\n");
            else if (!flat)
                sb_str(b, "\n");
        }
        if (!flat && n > 0) sb_indent(b, indent);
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
    if (!d || !text) return tlbf_error_set(err, TLBF_EINVAL, "model JSON writer: NULL argument");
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
    if (!path) return tlbf_error_set(err, TLBF_EINVAL, "model JSON writer: NULL path");
    char *text;
    int rc = tlbf_model_write_json_string(d, &text, err);
    if (rc) return rc;
    FILE *f = fopen(path, "wb");
    if (!f) {
        free(text);
        return tlbf_error_set(err, TLBF_EIO, "%s: cannot write: %s", path, strerror(errno));
    }
    const size_t n = strlen(text);
    const int bad = fwrite(text, 1, n, f) != n;
    free(text);
    if (fclose(f) != 0 || bad) return tlbf_error_set(err, TLBF_EIO, "%s: write failed", path);
    return TLBF_OK;
}
