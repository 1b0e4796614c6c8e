/* wrap_check.c - what the analytic path engine refuses, before it solves:
 * every message names the path (layout->name) and, where one is at fault,
 * the wrap surface (docs/paths.md, "The analytic engine"). */
#include "wrap_internal.h"

#include <math.h>

static const char *name_of(const char *name)
{
    return name && name[0] ? name : "(unnamed)";
}

static int check_surface(const tlbf_path_layout *layout, const tlbf_wrap_surface *s, int w,
                         tlbf_error *err)
{
    const char *path = name_of(layout->name), *name = name_of(s->name);
    double size[3] = {0.0, 0.0, 0.0};
    const char *what = "radius";
    int n = 1;
    switch (s->type) {
    case TLBF_WRAP_SPHERE: size[0] = s->radius; break;
    case TLBF_WRAP_CYLINDER:
        size[0] = s->radius;
        size[1] = s->length;
        what = "radius and length";
        n = 2;
        break;
    case TLBF_WRAP_ELLIPSOID:
        for (int i = 0; i < 3; ++i)
            size[i] = s->radii[i];
        what = "semi-axes";
        n = 3;
        break;
    case TLBF_WRAP_TORUS:
        size[0] = s->inner_radius;
        size[1] = s->outer_radius;
        what = "inner and outer radius";
        n = 2;
        break;
    default:
        return tlbf_error_set(err, TLBF_EINVAL,
                              "path '%s': wrap %d: surface '%s' has type %d, "
                              "not a sphere, cylinder, ellipsoid or torus",
                              path, w, name, (int)s->type);
    }
    for (int i = 0; i < n; ++i)
        if (!(isfinite(size[i]) && size[i] > 0.0))
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "path '%s': wrap surface '%s': its %s must be positive and "
                                  "finite (got %g)",
                                  path, name, what, size[i]);
    if (s->quadrant_axis < -1 || s->quadrant_axis > 2 ||
        (s->quadrant_axis >= 0 && s->quadrant_sign != 1 && s->quadrant_sign != -1))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "path '%s': wrap surface '%s': quadrant axis %d sign %d is not "
                              "one of all, x, y, z, -x, -y, -z",
                              path, name, s->quadrant_axis, s->quadrant_sign);
    if ((unsigned)s->method > TLBF_WRAP_METHOD_AXIAL)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "path '%s': wrap surface '%s': method %d is not hybrid, midpoint "
                              "or axial",
                              path, name, (int)s->method);
    return TLBF_OK;
}

static int check_pose(const tlbf_path_layout *layout, const tlbf_wrap_surface *s,
                      const tlbf_pose *pose, tlbf_error *err)
{
    const char *path = name_of(layout->name), *name = name_of(s->name);
    if (!tlbf_all_finite(pose->R, 9) || !tlbf_all_finite(pose->p, 3))
        return tlbf_error_set(err, TLBF_ENUMERIC,
                              "path '%s': wrap surface '%s': its pose is not finite (NaN or Inf)",
                              path, name);
    double worst = 0.0;
    for (int i = 0; i < 3; ++i)
        for (int j = i; j < 3; ++j) {
            double d = 0.0;
            for (int k = 0; k < 3; ++k)
                d += pose->R[k + 3 * i] * pose->R[k + 3 * j];
            worst = fmax(worst, fabs(d - (i == j ? 1.0 : 0.0)));
        }
    if (worst > 1e-6)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "path '%s': wrap surface '%s': its pose's R is not a rotation "
                              "(R^T R differs from I by %g)",
                              path, name, worst);
    return TLBF_OK;
}

static int check_points(const tlbf_path_layout *layout, const tlbf_path_input *in, tlbf_error *err)
{
    const char *path = name_of(layout->name);
    if (in->n_active < 2 || in->n_active > layout->n_points || !in->active || !in->points)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "path '%s': %d active points of %d listed (a path needs at least "
                              "2, and points and indices)",
                              path, in->n_active, layout->n_points);
    for (int k = 0; k < in->n_active; ++k) {
        const int listed = in->active[k];
        if (listed < 0 || listed >= layout->n_points || (k > 0 && listed <= in->active[k - 1]))
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "path '%s': active point %d has listed index %d (must increase "
                                  "along the path, within 0..%d)",
                                  path, k, listed, layout->n_points - 1);
        if (!tlbf_all_finite(in->points + 3 * k, 3))
            return tlbf_error_set(err, TLBF_ENUMERIC,
                                  "path '%s': active point %d (listed point %d) is not finite "
                                  "(NaN or Inf)",
                                  path, k, listed);
    }
    return TLBF_OK;
}

int wrap_check_input(const tlbf_wrap_surface *surfaces, const tlbf_path_layout *layout,
                     const tlbf_path_input *in, const tlbf_path_solution *out, tlbf_error *err)
{
    if (!layout || !in || !out || !out->point_force)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "analytic path: layout, input and solution "
                              "(with point_force) are required");
    const char *path = name_of(layout->name);
    if (layout->n_points < 2 || layout->n_points > TLBF_WRAP_MAX_POINTS || layout->n_wraps < 0 ||
        layout->n_wraps > TLBF_WRAP_MAX_WRAPS)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "path '%s': %d points and %d wraps (the analytic engine takes 2..%d "
                              "points and up to %d wraps)",
                              path, layout->n_points, layout->n_wraps, TLBF_WRAP_MAX_POINTS,
                              TLBF_WRAP_MAX_WRAPS);
    int rc = check_points(layout, in, err);
    if (rc) return rc;
    if (layout->n_wraps == 0) return TLBF_OK;
    if (!surfaces || !layout->wraps || !in->wrap_pose || !out->wrap_force || !out->wrap_contact)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "path '%s': has %d wraps but no surfaces, wrap list, poses, "
                              "wrap_force or wrap_contact",
                              path, layout->n_wraps);
    for (int w = 0; w < layout->n_wraps; ++w) {
        const tlbf_path_wrap *wrap = &layout->wraps[w];
        if (wrap->surface < 0)
            return tlbf_error_set(err, TLBF_EINVAL, "path '%s': wrap %d names surface %d", path, w,
                                  wrap->surface);
        const tlbf_wrap_surface *s = &surfaces[wrap->surface];
        if (wrap->first_point >= layout->n_points || wrap->last_point >= layout->n_points ||
            (wrap->first_point >= 0 && wrap->last_point >= 0 &&
             wrap->first_point > wrap->last_point))
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "path '%s': wrap surface '%s': point range %d..%d is not "
                                  "within the path's %d points",
                                  path, name_of(s->name), wrap->first_point, wrap->last_point,
                                  layout->n_points);
        rc = check_surface(layout, s, w, err);
        if (!rc) rc = check_pose(layout, s, &in->wrap_pose[w], err);
        if (rc) return rc;
    }
    return TLBF_OK;
}
