/* model_muscle.c - what the description says about muscles beyond plain
 * data: the classes tlbf models, the four curves by index, and the wrap
 * surfaces the path engines take (tlbf_wrap_surface, tlbf_base.h) filled
 * from wrap objects and path wraps (docs/model-format.md, docs/paths.md). */
#include "tlbf_model.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

/* ------------------------------------------------------------ classes */

/* Kept in step with muscles/ (tlbf_muscle_create), which implements them. */
static const char *const modelled_classes[] = {"Thelen2003Muscle",
                                               "Thelen2003Muscle_Deprecated",
                                               "Schutte1993Muscle",
                                               "Schutte1993Muscle_Deprecated",
                                               "Millard2012EquilibriumMuscle",
                                               "Zajac1989",
                                               "PathActuator"};

const char *tlbf_muscle_classes_supported(void)
{
    return "Thelen2003Muscle, Thelen2003Muscle_Deprecated, Schutte1993Muscle, "
           "Schutte1993Muscle_Deprecated, Millard2012EquilibriumMuscle, Zajac1989, PathActuator";
}

int tlbf_muscle_class_is_modelled(const char *class_name)
{
    for (size_t i = 0; class_name && i < sizeof modelled_classes / sizeof *modelled_classes; ++i)
        if (strcmp(class_name, modelled_classes[i]) == 0) return 1;
    return 0;
}

/* ------------------------------------------------------------- curves */

static const char *const curve_names[TLBF_MUSCLE_CURVE_COUNT] = {
    "active_force_length", "passive_force_length", "tendon_force_length", "force_velocity"};

const char *tlbf_muscle_curve_name(int k)
{
    return k >= 0 && k < TLBF_MUSCLE_CURVE_COUNT ? curve_names[k] : NULL;
}

tlbf_function *tlbf_muscle_curve(tlbf_muscle_desc *m, int k, int **has)
{
    tlbf_function *f = NULL;
    int *h = NULL;
    switch (k) {
    case 0: f = &m->active_force_length, h = &m->has_active_force_length; break;
    case 1: f = &m->passive_force_length, h = &m->has_passive_force_length; break;
    case 2: f = &m->tendon_force_length, h = &m->has_tendon_force_length; break;
    case 3: f = &m->force_velocity, h = &m->has_force_velocity; break;
    default: break;
    }
    if (has) *has = h;
    return f;
}

const tlbf_function *tlbf_muscle_curve_const(const tlbf_muscle_desc *m, int k, int *has)
{
    int *h = NULL;
    /* the accessor only takes addresses; nothing is written through them */
    const tlbf_function *f = tlbf_muscle_curve((tlbf_muscle_desc *)m, k, &h);
    if (has) *has = h ? *h : 0;
    return f;
}

/* ------------------------------------------------------ wrap surfaces */

int tlbf_wrap_method_from_name(const char *name)
{
    if (!name || !name[0] || strcmp(name, "hybrid") == 0) return TLBF_WRAP_METHOD_HYBRID;
    if (strcmp(name, "midpoint") == 0) return TLBF_WRAP_METHOD_MIDPOINT;
    if (strcmp(name, "axial") == 0) return TLBF_WRAP_METHOD_AXIAL;
    return -1;
}

int tlbf_wrap_quadrant_parse(const char *quadrant, int *axis, int *sign)
{
    if (!quadrant) return -1;
    if (strcmp(quadrant, "all") == 0) {
        *axis = -1;
        *sign = 1;
        return 0;
    }
    const int negative = quadrant[0] == '-';
    const char *a = negative || quadrant[0] == '+' ? quadrant + 1 : quadrant;
    if (a[0] < 'x' || a[0] > 'z' || a[1] != '\0') return -1;
    *axis = a[0] - 'x';
    *sign = negative ? -1 : 1;
    return 0;
}

int tlbf_wrap_object_size_fault(const tlbf_wrap_object_desc *w, char *why, size_t size)
{
    const double *v[3] = {NULL, NULL, NULL};
    const char *names[3] = {NULL, NULL, NULL};
    switch (w->type) {
    case TLBF_WRAP_SPHERE: v[0] = &w->radius, names[0] = "radius"; break;
    case TLBF_WRAP_CYLINDER:
        v[0] = &w->radius, names[0] = "radius";
        v[1] = &w->length, names[1] = "length";
        break;
    case TLBF_WRAP_ELLIPSOID:
        for (int k = 0; k < 3; ++k)
            v[k] = &w->radii[k];
        names[0] = "radii[0]", names[1] = "radii[1]", names[2] = "radii[2]";
        break;
    case TLBF_WRAP_TORUS:
        v[0] = &w->inner_radius, names[0] = "inner_radius";
        v[1] = &w->outer_radius, names[1] = "outer_radius";
        break;
    default: snprintf(why, size, "unknown type %d", (int)w->type); return 1;
    }
    for (int k = 0; k < 3 && v[k]; ++k)
        if (!(isfinite(*v[k]) && *v[k] > 0)) {
            snprintf(why, size, "%s %g must be finite and positive", names[k], *v[k]);
            return 1;
        }
    /* OpenSim's WrapTorus refuses outer_radius <= inner_radius */
    if (w->type == TLBF_WRAP_TORUS && !(w->outer_radius > w->inner_radius)) {
        snprintf(why, size, "outer_radius %g must exceed inner_radius %g", w->outer_radius,
                 w->inner_radius);
        return 1;
    }
    why[0] = '\0';
    return 0;
}

int tlbf_wrap_object_surface(const tlbf_model_desc *d, int wrap_object, tlbf_wrap_surface *out,
                             tlbf_error *err)
{
    if (!d || !out) return tlbf_error_set(err, TLBF_EINVAL, "wrap surface: NULL argument");
    if (wrap_object < 0 || wrap_object >= d->n_wrap_objects)
        return tlbf_error_set(err, TLBF_EINVAL, "wrap surface: wrap object index %d of %d",
                              wrap_object, d->n_wrap_objects);
    const tlbf_wrap_object_desc *w = &d->wrap_objects[wrap_object];
    const char *name = w->name ? w->name : "";
    char fault[160];
    if (tlbf_wrap_object_size_fault(w, fault, sizeof fault))
        return tlbf_error_set(err, TLBF_EINVAL, "wrap object '%s': %s", name, fault);
    memset(out, 0, sizeof *out);
    if (!memchr(w->quadrant, '\0', sizeof w->quadrant) ||
        tlbf_wrap_quadrant_parse(w->quadrant, &out->quadrant_axis, &out->quadrant_sign))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "wrap object '%s': quadrant is not all, x, -x, y, -y, z or -z", name);
    out->name = name;
    out->type = w->type;
    out->radius = w->radius;
    out->length = w->length;
    memcpy(out->radii, w->radii, sizeof out->radii);
    out->inner_radius = w->inner_radius;
    out->outer_radius = w->outer_radius;
    out->method = TLBF_WRAP_METHOD_HYBRID;
    return TLBF_OK;
}

int tlbf_path_wrap_surface(const tlbf_model_desc *d, int muscle, int k, tlbf_wrap_surface *out,
                           tlbf_path_wrap *pw, tlbf_error *err)
{
    if (!d || !out) return tlbf_error_set(err, TLBF_EINVAL, "wrap surface: NULL argument");
    if (muscle < 0 || muscle >= d->n_muscles)
        return tlbf_error_set(err, TLBF_EINVAL, "wrap surface: muscle index %d of %d", muscle,
                              d->n_muscles);
    const tlbf_muscle_desc *m = &d->muscles[muscle];
    if (k < 0 || k >= m->n_wraps)
        return tlbf_error_set(err, TLBF_EINVAL, "muscle '%s': path wrap index %d of %d",
                              m->name ? m->name : "", k, m->n_wraps);
    const tlbf_path_wrap_desc *w = &m->wraps[k];
    int rc = tlbf_wrap_object_surface(d, w->wrap_object, out, err);
    if (rc) return tlbf_error_prefix(err, "muscle '%s': ", m->name ? m->name : "");
    const int method = tlbf_wrap_method_from_name(w->method);
    if (method < 0)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "muscle '%s': path wrap %d: method '%s' is not hybrid, midpoint or "
                              "axial",
                              m->name ? m->name : "", k + 1, w->method);
    out->method = (tlbf_wrap_method)method;
    if (pw) {
        pw->surface = w->wrap_object;
        /* OpenSim: ranges are 1-based and inclusive; -1 -1 is the whole
         * path, and one -1 leaves that end open (the first or last point) */
        const int whole = w->range[0] <= 0 && w->range[1] <= 0;
        pw->first_point = whole ? -1 : w->range[0] > 0 ? w->range[0] - 1 : 0;
        pw->last_point = whole ? -1 : w->range[1] > 0 ? w->range[1] - 1 : m->n_points - 1;
    }
    return TLBF_OK;
}
