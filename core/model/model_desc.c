/* model_desc.c - the model description's lifecycle (init, free, deep copy,
 * equality), name lookups, builders that append elements and the
 * degree-of-freedom count; validation is in model_validate.c. */
#include "tlbf_model.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const double pi = 3.14159265358979323846;

/* ------------------------------------------------------------ helpers */

/* A copy of s, "" for NULL (the description's strings are never NULL). */
static char *strdup_or_empty(const char *s)
{
    return tlbf_strdup(s ? s : "");
}

static const char *str_or_empty(const char *s)
{
    return s ? s : "";
}

static int same_str(const char *a, const char *b)
{
    return strcmp(str_or_empty(a), str_or_empty(b)) == 0;
}

static int same_dbl(const double *a, const double *b, size_t n)
{
    return n == 0 || memcmp(a, b, n * sizeof *a) == 0;
}

static int same_int(const int *a, const int *b, size_t n)
{
    return n == 0 || memcmp(a, b, n * sizeof *a) == 0;
}

/* Append one zeroed element to an array of `size`-byte elements; returns its
 * index or -1 on allocation failure. The description keeps no capacities,
 * so the array is taken as full (capacity = count). */
static int append_zeroed(void **array, int *count, size_t size)
{
    int capacity = *count;
    if (tlbf_array_reserve(array, &capacity, *count + 1, size) != TLBF_OK) return -1;
    return (*count)++;
}

/* ---------------------------------------------------------- joint types */

static const char *const joint_type_names[TLBF_JOINT_TYPE_COUNT] = {
    "weld", "pin", "universal", "gimbal", "ball", "free", "custom"};

const char *tlbf_joint_type_name(tlbf_joint_type t)
{
    return (int)t >= 0 && t < TLBF_JOINT_TYPE_COUNT ? joint_type_names[t] : NULL;
}

int tlbf_joint_type_from_name(const char *name)
{
    for (int t = 0; name && t < TLBF_JOINT_TYPE_COUNT; ++t)
        if (strcmp(name, joint_type_names[t]) == 0) return t;
    return -1;
}

/* ------------------------------------------------------------- freeing */

static void free_point(tlbf_path_point_desc *p)
{
    free(p->name);
    for (int k = 0; k < 3; ++k)
        tlbf_function_free(&p->moving_function[k]);
}

static void free_muscle(tlbf_muscle_desc *m)
{
    free(m->name);
    free(m->class_name);
    for (int i = 0; i < m->n_params; ++i)
        free(m->params[i].name);
    free(m->params);
    for (int i = 0; i < m->n_points; ++i)
        free_point(&m->points[i]);
    free(m->points);
    for (int i = 0; i < m->n_wraps; ++i)
        free(m->wraps[i].method);
    free(m->wraps);
    for (int k = 0; k < TLBF_MUSCLE_CURVE_COUNT; ++k)
        tlbf_function_free(tlbf_muscle_curve(m, k, NULL));
}

void tlbf_model_desc_free(tlbf_model_desc *d)
{
    if (!d) return;
    free(d->name);
    free(d->source);
    for (int i = 0; i < d->n_metadata; ++i) {
        free(d->metadata_keys ? d->metadata_keys[i] : NULL);
        free(d->metadata_values ? d->metadata_values[i] : NULL);
    }
    free(d->metadata_keys);
    free(d->metadata_values);
    for (int i = 0; i < d->n_bodies; ++i)
        free(d->bodies[i].name);
    free(d->bodies);
    for (int i = 0; i < d->n_joints; ++i) {
        free(d->joints[i].name);
        for (int k = 0; k < 6; ++k)
            tlbf_function_free(&d->joints[i].axes[k].function);
    }
    free(d->joints);
    for (int i = 0; i < d->n_coords; ++i)
        free(d->coords[i].name);
    free(d->coords);
    for (int i = 0; i < d->n_couplings; ++i) {
        free(d->couplings[i].name);
        tlbf_function_free(&d->couplings[i].function);
    }
    free(d->couplings);
    for (int i = 0; i < d->n_muscles; ++i)
        free_muscle(&d->muscles[i]);
    free(d->muscles);
    for (int i = 0; i < d->n_wrap_objects; ++i)
        free(d->wrap_objects[i].name);
    free(d->wrap_objects);
    for (int i = 0; i < d->n_meshes; ++i)
        free(d->meshes[i].file);
    free(d->meshes);
    memset(d, 0, sizeof *d);
}

/* ------------------------------------------------------------ building */

int tlbf_model_desc_init(tlbf_model_desc *d, const char *name, tlbf_error *err)
{
    if (!d) return tlbf_error_set(err, TLBF_EINVAL, "model: NULL description");
    memset(d, 0, sizeof *d);
    d->name = strdup_or_empty(name);
    d->source = strdup_or_empty("");
    d->gravity[1] = -9.80665; /* OpenSim's default gravity */
    if (!d->name || !d->source || tlbf_model_add_body(d, "ground", err) < 0) {
        tlbf_model_desc_free(d);
        return tlbf_error_set(err, TLBF_ENOMEM, "model: out of memory");
    }
    return TLBF_OK;
}

/* Append one zeroed entry to arr (count entries) whose string member `field`
 * is a copy of str, and set idx to its index; on allocation failure return
 * TLBF_ENOMEM naming `what`, with arr as it was. */
#define ADD_WITH_STRING(arr, count, field, str, err, what)                                         \
    do {                                                                                           \
        int i_ = append_zeroed((void **)&(arr), &(count), sizeof *(arr));                          \
        if (i_ < 0) return tlbf_error_set(err, TLBF_ENOMEM, "model: out of memory (%s)", what);    \
        (arr)[i_].field = strdup_or_empty(str);                                                    \
        if (!(arr)[i_].field) {                                                                    \
            (count)--;                                                                             \
            return tlbf_error_set(err, TLBF_ENOMEM, "model: out of memory (%s)", what);            \
        }                                                                                          \
        idx = i_;                                                                                  \
    } while (0)

#define ADD_NAMED(arr, count, name_, err, what) ADD_WITH_STRING(arr, count, name, name_, err, what)

int tlbf_model_add_body(tlbf_model_desc *d, const char *name, tlbf_error *err)
{
    int idx;
    ADD_NAMED(d->bodies, d->n_bodies, name, err, "body");
    return idx;
}

int tlbf_model_add_joint(tlbf_model_desc *d, const char *name, tlbf_joint_type type, int parent,
                         int child, tlbf_error *err)
{
    int idx;
    ADD_NAMED(d->joints, d->n_joints, name, err, "joint");
    tlbf_joint_desc *j = &d->joints[idx];
    j->type = type;
    j->parent = parent;
    j->child = child;
    return idx;
}

void tlbf_coordinate_default_range(tlbf_motion_type motion, double range[2])
{
    const double limit = motion == TLBF_MOTION_TRANSLATIONAL ? 1.0 : pi;
    range[0] = -limit;
    range[1] = limit;
}

int tlbf_model_add_coordinate(tlbf_model_desc *d, const char *name, int joint,
                              tlbf_motion_type motion, tlbf_error *err)
{
    int idx;
    ADD_NAMED(d->coords, d->n_coords, name, err, "coordinate");
    tlbf_coordinate_desc *c = &d->coords[idx];
    c->joint = joint;
    c->motion = motion;
    tlbf_coordinate_default_range(motion, c->range);
    if (joint >= 0 && joint < d->n_joints && d->joints[joint].n_coords < 6) {
        tlbf_joint_desc *j = &d->joints[joint];
        j->coords[j->n_coords++] = idx;
    }
    return idx;
}

int tlbf_model_add_coupling(tlbf_model_desc *d, const char *name, tlbf_error *err)
{
    int idx;
    ADD_NAMED(d->couplings, d->n_couplings, name, err, "coupling");
    d->couplings[idx].dependent = -1;
    d->couplings[idx].active = 1;
    return idx;
}

int tlbf_model_add_muscle(tlbf_model_desc *d, const char *name, const char *class_name,
                          tlbf_error *err)
{
    int idx;
    ADD_NAMED(d->muscles, d->n_muscles, name, err, "muscle");
    d->muscles[idx].class_name = strdup_or_empty(class_name);
    if (!d->muscles[idx].class_name)
        return tlbf_error_set(err, TLBF_ENOMEM, "model: out of memory (muscle)");
    return idx;
}

int tlbf_muscle_add_point(tlbf_muscle_desc *m, const char *name, tlbf_path_point_type type,
                          int body, tlbf_error *err)
{
    int idx;
    ADD_NAMED(m->points, m->n_points, name, err, "path point");
    tlbf_path_point_desc *p = &m->points[idx];
    p->type = type;
    p->body = body;
    p->coordinate = -1;
    for (int k = 0; k < 3; ++k)
        p->moving_coordinate[k] = -1;
    return idx;
}

int tlbf_muscle_add_param(tlbf_muscle_desc *m, const char *name, double value, tlbf_error *err)
{
    int idx;
    ADD_NAMED(m->params, m->n_params, name, err, "muscle parameter");
    m->params[idx].value = value;
    return idx;
}

int tlbf_muscle_add_wrap(tlbf_muscle_desc *m, int wrap_object, const char *method, int range_first,
                         int range_last, tlbf_error *err)
{
    int idx;
    ADD_WITH_STRING(m->wraps, m->n_wraps, method, method, err, "path wrap");
    tlbf_path_wrap_desc *w = &m->wraps[idx];
    w->wrap_object = wrap_object;
    w->range[0] = range_first;
    w->range[1] = range_last;
    return idx;
}

int tlbf_model_add_wrap_object(tlbf_model_desc *d, const char *name, tlbf_wrap_type type, int body,
                               tlbf_error *err)
{
    int idx;
    ADD_NAMED(d->wrap_objects, d->n_wrap_objects, name, err, "wrap object");
    tlbf_wrap_object_desc *w = &d->wrap_objects[idx];
    w->type = type;
    w->body = body;
    w->active = 1;
    memcpy(w->quadrant, "all", 4);
    return idx;
}

int tlbf_model_add_mesh(tlbf_model_desc *d, const char *file, int body, tlbf_error *err)
{
    int idx;
    ADD_WITH_STRING(d->meshes, d->n_meshes, file, file, err, "mesh");
    tlbf_mesh_desc *m = &d->meshes[idx];
    m->frame_body = body;
    m->scale[0] = m->scale[1] = m->scale[2] = 1.0;
    return idx;
}

int tlbf_model_add_metadata(tlbf_model_desc *d, const char *key, const char *value, tlbf_error *err)
{
    char **k = realloc(d->metadata_keys, ((size_t)d->n_metadata + 1) * sizeof *k);
    if (!k) return tlbf_error_set(err, TLBF_ENOMEM, "model: out of memory (metadata)");
    d->metadata_keys = k;
    char **v = realloc(d->metadata_values, ((size_t)d->n_metadata + 1) * sizeof *v);
    if (!v) return tlbf_error_set(err, TLBF_ENOMEM, "model: out of memory (metadata)");
    d->metadata_values = v;
    char *ks = strdup_or_empty(key), *vs = strdup_or_empty(value);
    if (!ks || !vs) {
        free(ks);
        free(vs);
        return tlbf_error_set(err, TLBF_ENOMEM, "model: out of memory (metadata)");
    }
    k[d->n_metadata] = ks;
    v[d->n_metadata] = vs;
    return d->n_metadata++;
}

/* ------------------------------------------------------------- copying */

static int copy_fn(tlbf_function *dst, const tlbf_function *src)
{
    return tlbf_function_copy(dst, src, NULL) == TLBF_OK;
}

/* Duplicate an array of n elements of `size` bytes (NULL when n == 0). */
static int dup_block(void **dst, const void *src, int n, size_t size)
{
    *dst = NULL;
    if (n <= 0 || !src) return 1;
    *dst = malloc((size_t)n * size);
    if (!*dst) return 0;
    memcpy(*dst, src, (size_t)n * size);
    return 1;
}

/* Deep copy of a muscle whose struct has already been shallow-copied into m;
 * on failure m owns whatever was duplicated (free_muscle releases it). */
static int deep_muscle(tlbf_muscle_desc *m)
{
    const tlbf_muscle_desc s = *m;
    m->name = NULL;
    m->class_name = NULL;
    m->params = NULL;
    m->points = NULL;
    m->wraps = NULL;
    for (int k = 0; k < TLBF_MUSCLE_CURVE_COUNT; ++k)
        memset(tlbf_muscle_curve(m, k, NULL), 0, sizeof(tlbf_function));
    int np = m->n_params, npt = m->n_points, nw = m->n_wraps;
    m->n_params = m->n_points = m->n_wraps = 0;
    for (int k = 0; k < TLBF_MUSCLE_CURVE_COUNT; ++k)
        if (!copy_fn(tlbf_muscle_curve(m, k, NULL), tlbf_muscle_curve_const(&s, k, NULL)))
            return 0;
    if (!(m->name = strdup_or_empty(s.name)) || !(m->class_name = strdup_or_empty(s.class_name)))
        return 0;
    if (!dup_block((void **)&m->params, s.params, np, sizeof *s.params)) return 0;
    for (int i = 0; i < np; ++i)
        m->params[i].name = NULL;
    m->n_params = np;
    for (int i = 0; i < np; ++i)
        if (!(m->params[i].name = strdup_or_empty(s.params[i].name))) return 0;
    if (npt > 0) {
        m->points = calloc((size_t)npt, sizeof *m->points);
        if (!m->points) return 0;
        m->n_points = npt;
        for (int i = 0; i < npt; ++i) {
            tlbf_path_point_desc *p = &m->points[i];
            *p = s.points[i];
            p->name = NULL;
            memset(p->moving_function, 0, sizeof p->moving_function);
            if (!(p->name = strdup_or_empty(s.points[i].name))) return 0;
            for (int k = 0; k < 3; ++k)
                if (!copy_fn(&p->moving_function[k], &s.points[i].moving_function[k])) return 0;
        }
    }
    if (nw > 0) {
        m->wraps = calloc((size_t)nw, sizeof *m->wraps);
        if (!m->wraps) return 0;
        m->n_wraps = nw;
        for (int i = 0; i < nw; ++i) {
            m->wraps[i] = s.wraps[i];
            if (!(m->wraps[i].method = strdup_or_empty(s.wraps[i].method))) return 0;
        }
    }
    return 1;
}

int tlbf_model_desc_copy(tlbf_model_desc *dst, const tlbf_model_desc *src, tlbf_error *err)
{
    if (!dst || !src) return tlbf_error_set(err, TLBF_EINVAL, "model copy: NULL argument");
    tlbf_model_desc d;
    memset(&d, 0, sizeof d);
    memcpy(d.gravity, src->gravity, sizeof d.gravity);
    int ok = (d.name = strdup_or_empty(src->name)) && (d.source = strdup_or_empty(src->source));
    for (int i = 0; ok && i < src->n_metadata; ++i)
        ok = tlbf_model_add_metadata(&d, src->metadata_keys[i], src->metadata_values[i], NULL) >= 0;

#define COPY_ARRAY(field, count)                                                                   \
    if (ok && src->count > 0) {                                                                    \
        d.field = calloc((size_t)src->count, sizeof *d.field);                                     \
        ok = d.field != NULL;                                                                      \
        if (ok) d.count = src->count;                                                              \
    }
    COPY_ARRAY(bodies, n_bodies)
    for (int i = 0; ok && i < d.n_bodies; ++i) {
        d.bodies[i] = src->bodies[i];
        ok = (d.bodies[i].name = strdup_or_empty(src->bodies[i].name)) != NULL;
    }
    COPY_ARRAY(joints, n_joints)
    for (int i = 0; ok && i < d.n_joints; ++i) {
        tlbf_joint_desc *j = &d.joints[i];
        *j = src->joints[i];
        j->name = NULL;
        for (int k = 0; k < 6; ++k)
            memset(&j->axes[k].function, 0, sizeof j->axes[k].function);
        ok = (j->name = strdup_or_empty(src->joints[i].name)) != NULL;
        for (int k = 0; ok && k < 6; ++k)
            ok = copy_fn(&j->axes[k].function, &src->joints[i].axes[k].function);
    }
    COPY_ARRAY(coords, n_coords)
    for (int i = 0; ok && i < d.n_coords; ++i) {
        d.coords[i] = src->coords[i];
        ok = (d.coords[i].name = strdup_or_empty(src->coords[i].name)) != NULL;
    }
    COPY_ARRAY(couplings, n_couplings)
    for (int i = 0; ok && i < d.n_couplings; ++i) {
        tlbf_coupling_desc *c = &d.couplings[i];
        *c = src->couplings[i];
        c->name = NULL;
        memset(&c->function, 0, sizeof c->function);
        ok = (c->name = strdup_or_empty(src->couplings[i].name)) != NULL &&
            copy_fn(&c->function, &src->couplings[i].function);
    }
    COPY_ARRAY(muscles, n_muscles)
    for (int i = 0; ok && i < d.n_muscles; ++i) {
        d.muscles[i] = src->muscles[i];
        ok = deep_muscle(&d.muscles[i]);
        if (!ok) /* release the partial muscle and the untouched rest */
            for (int r = i + 1; r < d.n_muscles; ++r)
                memset(&d.muscles[r], 0, sizeof d.muscles[r]);
    }
    COPY_ARRAY(wrap_objects, n_wrap_objects)
    for (int i = 0; ok && i < d.n_wrap_objects; ++i) {
        d.wrap_objects[i] = src->wrap_objects[i];
        ok = (d.wrap_objects[i].name = strdup_or_empty(src->wrap_objects[i].name)) != NULL;
    }
    COPY_ARRAY(meshes, n_meshes)
    for (int i = 0; ok && i < d.n_meshes; ++i) {
        d.meshes[i] = src->meshes[i];
        ok = (d.meshes[i].file = strdup_or_empty(src->meshes[i].file)) != NULL;
    }
#undef COPY_ARRAY
    if (!ok) {
        /* elements past the failure point may still alias src: clear them */
        tlbf_model_desc_free(&d);
        return tlbf_error_set(err, TLBF_ENOMEM, "model copy: out of memory");
    }
    *dst = d;
    return TLBF_OK;
}

/* ------------------------------------------------------------ equality */

static int same_frame(const tlbf_frame_desc *a, const tlbf_frame_desc *b)
{
    return same_dbl(a->translation, b->translation, 3) &&
        same_dbl(a->rotation_xyz, b->rotation_xyz, 3);
}

static int same_point(const tlbf_path_point_desc *a, const tlbf_path_point_desc *b)
{
    if (!same_str(a->name, b->name) || a->type != b->type || a->body != b->body ||
        !same_dbl(a->location, b->location, 3))
        return 0;
    if (a->type == TLBF_POINT_CONDITIONAL &&
        (a->coordinate != b->coordinate || !same_dbl(a->range, b->range, 2)))
        return 0;
    if (a->type == TLBF_POINT_MOVING)
        for (int k = 0; k < 3; ++k)
            if (a->moving_coordinate[k] != b->moving_coordinate[k] ||
                !tlbf_function_equal(&a->moving_function[k], &b->moving_function[k]))
                return 0;
    return 1;
}

static int same_muscle(const tlbf_muscle_desc *a, const tlbf_muscle_desc *b)
{
    if (!same_str(a->name, b->name) || !same_str(a->class_name, b->class_name) ||
        !same_dbl(&a->max_isometric_force, &b->max_isometric_force, 1) ||
        !same_dbl(&a->optimal_fiber_length, &b->optimal_fiber_length, 1) ||
        !same_dbl(&a->tendon_slack_length, &b->tendon_slack_length, 1) ||
        !same_dbl(&a->pennation_angle, &b->pennation_angle, 1) ||
        !same_dbl(&a->max_contraction_velocity, &b->max_contraction_velocity, 1) ||
        a->n_params != b->n_params || a->n_points != b->n_points || a->n_wraps != b->n_wraps)
        return 0;
    for (int i = 0; i < a->n_params; ++i)
        if (!same_str(a->params[i].name, b->params[i].name) ||
            !same_dbl(&a->params[i].value, &b->params[i].value, 1))
            return 0;
    for (int i = 0; i < a->n_points; ++i)
        if (!same_point(&a->points[i], &b->points[i])) return 0;
    for (int i = 0; i < a->n_wraps; ++i)
        if (a->wraps[i].wrap_object != b->wraps[i].wrap_object ||
            !same_str(a->wraps[i].method, b->wraps[i].method) ||
            !same_int(a->wraps[i].range, b->wraps[i].range, 2))
            return 0;
    for (int k = 0; k < TLBF_MUSCLE_CURVE_COUNT; ++k) {
        int ha, hb;
        const tlbf_function *fa = tlbf_muscle_curve_const(a, k, &ha);
        const tlbf_function *fb = tlbf_muscle_curve_const(b, k, &hb);
        if (ha != hb || (ha && !tlbf_function_equal(fa, fb))) return 0;
    }
    return 1;
}

static int same_wrap_object(const tlbf_wrap_object_desc *a, const tlbf_wrap_object_desc *b)
{
    if (!same_str(a->name, b->name) || a->type != b->type || a->body != b->body ||
        !same_frame(&a->frame, &b->frame) || a->active != b->active ||
        strncmp(a->quadrant, b->quadrant, sizeof a->quadrant) != 0)
        return 0;
    switch (a->type) {
    case TLBF_WRAP_SPHERE: return same_dbl(&a->radius, &b->radius, 1);
    case TLBF_WRAP_CYLINDER:
        return same_dbl(&a->radius, &b->radius, 1) && same_dbl(&a->length, &b->length, 1);
    case TLBF_WRAP_ELLIPSOID: return same_dbl(a->radii, b->radii, 3);
    case TLBF_WRAP_TORUS:
        return same_dbl(&a->inner_radius, &b->inner_radius, 1) &&
            same_dbl(&a->outer_radius, &b->outer_radius, 1);
    }
    return 1;
}

/* Equality of the model itself: where it was read from (source, loc) and
 * fields that the element's type does not use are not compared, so a model
 * equals its own round trip through any writer. */
int tlbf_model_desc_equal(const tlbf_model_desc *a, const tlbf_model_desc *b)
{
    if (a == b) return 1;
    if (!a || !b) return 0;
    if (!same_str(a->name, b->name) || !same_dbl(a->gravity, b->gravity, 3) ||
        a->n_metadata != b->n_metadata || a->n_bodies != b->n_bodies ||
        a->n_joints != b->n_joints || a->n_coords != b->n_coords ||
        a->n_couplings != b->n_couplings || a->n_muscles != b->n_muscles ||
        a->n_wrap_objects != b->n_wrap_objects || a->n_meshes != b->n_meshes)
        return 0;
    for (int i = 0; i < a->n_metadata; ++i)
        if (!same_str(a->metadata_keys[i], b->metadata_keys[i]) ||
            !same_str(a->metadata_values[i], b->metadata_values[i]))
            return 0;
    for (int i = 0; i < a->n_bodies; ++i) {
        const tlbf_body_desc *x = &a->bodies[i], *y = &b->bodies[i];
        if (!same_str(x->name, y->name) || !same_dbl(&x->mass, &y->mass, 1) ||
            !same_dbl(x->mass_center, y->mass_center, 3) || !same_dbl(x->inertia, y->inertia, 6))
            return 0;
    }
    for (int i = 0; i < a->n_joints; ++i) {
        const tlbf_joint_desc *x = &a->joints[i], *y = &b->joints[i];
        if (!same_str(x->name, y->name) || x->type != y->type || x->parent != y->parent ||
            x->child != y->child || !same_frame(&x->in_parent, &y->in_parent) ||
            !same_frame(&x->in_child, &y->in_child) || x->n_coords != y->n_coords ||
            x->n_coords < 0 || x->n_coords > 6 ||
            !same_int(x->coords, y->coords, (size_t)x->n_coords))
            return 0;
        if (x->type == TLBF_JOINT_CUSTOM)
            for (int k = 0; k < 6; ++k) {
                const tlbf_axis_desc *p = &x->axes[k], *q = &y->axes[k];
                if (!same_dbl(p->axis, q->axis, 3) || p->n_coords != q->n_coords ||
                    p->n_coords < 0 || p->n_coords > 6 ||
                    !same_int(p->coords, q->coords, (size_t)p->n_coords) ||
                    !tlbf_function_equal(&p->function, &q->function))
                    return 0;
            }
    }
    for (int i = 0; i < a->n_coords; ++i) {
        const tlbf_coordinate_desc *x = &a->coords[i], *y = &b->coords[i];
        if (!same_str(x->name, y->name) || x->joint != y->joint || x->motion != y->motion ||
            !same_dbl(x->range, y->range, 2) ||
            !same_dbl(&x->default_value, &y->default_value, 1) ||
            !same_dbl(&x->default_speed, &y->default_speed, 1) || !x->locked != !y->locked ||
            !x->clamped != !y->clamped)
            return 0;
    }
    for (int i = 0; i < a->n_couplings; ++i) {
        const tlbf_coupling_desc *x = &a->couplings[i], *y = &b->couplings[i];
        if (!same_str(x->name, y->name) || x->dependent != y->dependent ||
            x->n_independent != y->n_independent || x->n_independent < 0 || x->n_independent > 6 ||
            !same_int(x->independent, y->independent, (size_t)x->n_independent) ||
            !tlbf_function_equal(&x->function, &y->function) || !x->active != !y->active)
            return 0;
    }
    for (int i = 0; i < a->n_muscles; ++i)
        if (!same_muscle(&a->muscles[i], &b->muscles[i])) return 0;
    for (int i = 0; i < a->n_wrap_objects; ++i)
        if (!same_wrap_object(&a->wrap_objects[i], &b->wrap_objects[i])) return 0;
    for (int i = 0; i < a->n_meshes; ++i) {
        const tlbf_mesh_desc *x = &a->meshes[i], *y = &b->meshes[i];
        if (!same_str(x->file, y->file) || !same_dbl(x->scale, y->scale, 3) ||
            x->frame_body != y->frame_body || !same_frame(&x->offset, &y->offset))
            return 0;
    }
    return 1;
}

/* ------------------------------------------------------------- lookups */

#define FIND(arr, count)                                                                           \
    do {                                                                                           \
        if (!d || !name) return -1;                                                                \
        for (int i = 0; i < d->count; ++i)                                                         \
            if (d->arr[i].name && strcmp(d->arr[i].name, name) == 0) return i;                     \
        return -1;                                                                                 \
    } while (0)

int tlbf_model_find_body(const tlbf_model_desc *d, const char *name)
{
    FIND(bodies, n_bodies);
}
int tlbf_model_find_joint(const tlbf_model_desc *d, const char *name)
{
    FIND(joints, n_joints);
}
int tlbf_model_find_coordinate(const tlbf_model_desc *d, const char *name)
{
    FIND(coords, n_coords);
}
int tlbf_model_find_muscle(const tlbf_model_desc *d, const char *name)
{
    FIND(muscles, n_muscles);
}
int tlbf_model_find_coupling(const tlbf_model_desc *d, const char *name)
{
    FIND(couplings, n_couplings);
}
int tlbf_model_find_wrap_object(const tlbf_model_desc *d, const char *name)
{
    FIND(wrap_objects, n_wrap_objects);
}

/* ------------------------------------------------------------- counting */

int tlbf_model_unlocked_coordinates(const tlbf_model_desc *d)
{
    int n = 0;
    for (int i = 0; d && i < d->n_coords; ++i)
        n += !d->coords[i].locked;
    return n;
}

int tlbf_model_dof(const tlbf_model_desc *d)
{
    int n = tlbf_model_unlocked_coordinates(d);
    for (int i = 0; d && i < d->n_couplings; ++i) {
        const tlbf_coupling_desc *c = &d->couplings[i];
        if (c->active && c->dependent >= 0 && c->dependent < d->n_coords &&
            !d->coords[c->dependent].locked)
            --n;
    }
    return n;
}
