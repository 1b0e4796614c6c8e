/* model_validate.c - validation of a model description: finite numbers,
 * physical inertias, a tree of joints, coordinates within their ranges,
 * couplings, wrap objects and muscles; each error names the element and,
 * where the description keeps one, the file and line it came from. */
#include "tlbf_model.h"

#include <lapacke.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------ validation */

/* Error with the model's source (and the element's line, when known). */
static int fail_at(const tlbf_model_desc *d, tlbf_source_loc loc, tlbf_error *err, int code,
                   const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;

static int fail_at(const tlbf_model_desc *d, tlbf_source_loc loc, tlbf_error *err, int code,
                   const char *fmt, ...)
{
    char msg[TLBF_ERROR_MESSAGE_SIZE];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    const char *src = d->source && d->source[0] ? d->source
        : d->name && d->name[0]                 ? d->name
                                                : "model";
    if (loc.line > 0) return tlbf_error_set(err, code, "%.400s:%d: %.600s", src, loc.line, msg);
    return tlbf_error_set(err, code, "%.400s: %.600s", src, msg);
}

static const tlbf_source_loc no_loc = {0};

static const char *nm(const char *s)
{
    return s ? s : "(null)";
}

static int finite3(const double v[3])
{
    return tlbf_all_finite(v, 3);
}

static int frame_finite(const tlbf_frame_desc *f)
{
    return finite3(f->translation) && finite3(f->rotation_xyz);
}

/* Mobilities each joint type has (CUSTOM: 0..6). */
static int joint_mobilities(tlbf_joint_type t)
{
    switch (t) {
    case TLBF_JOINT_WELD: return 0;
    case TLBF_JOINT_PIN: return 1;
    case TLBF_JOINT_UNIVERSAL: return 2;
    case TLBF_JOINT_GIMBAL:
    case TLBF_JOINT_BALL: return 3;
    case TLBF_JOINT_FREE: return 6;
    default: return -1;
    }
}

static void copy_text(char *dst, size_t size, const char *src)
{
    size_t n = strlen(src);
    if (n >= size) n = size - 1;
    memcpy(dst, src, n);
    dst[n] = '\0';
}

/* Check a function as prepare would (on a scratch copy), require that it has
 * been prepared, and that it takes `n_args` arguments. Writes the reason into
 * why (empty when fine). */
static int check_function(const tlbf_function *f, int n_args, char *why, size_t why_size)
{
    why[0] = '\0';
    tlbf_function tmp;
    tlbf_error e;
    tlbf_error_clear(&e);
    if (tlbf_function_copy(&tmp, f, &e) != TLBF_OK) {
        copy_text(why, why_size, e.message);
        return e.code;
    }
    int rc = tlbf_function_prepare(&tmp, &e);
    tlbf_function_free(&tmp);
    if (rc != TLBF_OK) {
        copy_text(why, why_size, e.message);
        return rc;
    }
    const int knots = f->type == TLBF_FN_NATURAL_CUBIC_SPLINE || f->type == TLBF_FN_SIMM_SPLINE ||
        f->type == TLBF_FN_PIECEWISE_LINEAR;
    if (knots && !f->work) {
        snprintf(why, why_size, "function not prepared (call tlbf_function_prepare)");
        return TLBF_EINVAL;
    }
    if (f->type != TLBF_FN_CONSTANT && f->n_args != n_args) {
        snprintf(why, why_size, "function takes %d argument%s but %d coordinate%s given", f->n_args,
                 f->n_args == 1 ? "" : "s", n_args, n_args == 1 ? " is" : "s are");
        return TLBF_EINVAL;
    }
    return TLBF_OK;
}

/* Principal moments of a symmetric inertia (LAPACKE_dsyev), ascending. */
static int principal_moments(const double in[6], double lambda[3])
{
    /* column-major 3x3 tensor: Ixx Iyy Izz Ixy Ixz Iyz */
    double A[9] = {in[0], in[3], in[4], in[3], in[1], in[5], in[4], in[5], in[2]};
    return LAPACKE_dsyev(LAPACK_COL_MAJOR, 'N', 'U', 3, A, 3, lambda);
}

int tlbf_inertia_check(const double inertia[6], double lam[3])
{
    if (principal_moments(inertia, lam) != 0) return TLBF_ENUMERIC;
    const double tol = 1e-9 * (fabs(lam[0]) + fabs(lam[1]) + fabs(lam[2]));
    if (lam[0] < -tol) return 1;
    if (lam[0] + lam[1] < lam[2] - tol) return 2;
    return 0;
}

#define DUP_NAMES(arr, count, what)                                                                \
    for (int i = 0; i < d->count; ++i) {                                                           \
        const char *n_ = d->arr[i].name;                                                           \
        if (!n_ || !n_[0])                                                                         \
            return fail_at(d, d->arr[i].loc, err, TLBF_EINVAL, "%s[%d]: has no name", what, i);    \
        for (int j_ = 0; j_ < i; ++j_)                                                             \
            if (d->arr[j_].name && strcmp(d->arr[j_].name, n_) == 0)                               \
                return fail_at(d, d->arr[i].loc, err, TLBF_EINVAL,                                 \
                               "%s[%d] '%s': name already used by %s[%d]", what, i, n_, what, j_); \
    }

static int validate_bodies(const tlbf_model_desc *d, int flags, const int *joint_of,
                           tlbf_error *err)
{
    for (int i = 0; i < d->n_bodies; ++i) {
        const tlbf_body_desc *b = &d->bodies[i];
        const char *n = nm(b->name);
        if (!isfinite(b->mass))
            return fail_at(d, b->loc, err, TLBF_ENUMERIC, "bodies[%d] '%s': mass %g is not finite",
                           i, n, b->mass);
        if (!finite3(b->mass_center))
            return fail_at(d, b->loc, err, TLBF_ENUMERIC,
                           "bodies[%d] '%s': mass_center is not finite", i, n);
        if (!tlbf_all_finite(b->inertia, 6))
            return fail_at(d, b->loc, err, TLBF_ENUMERIC, "bodies[%d] '%s': inertia is not finite",
                           i, n);
        if (i == 0) continue; /* ground: mass properties are not used */
        const int j = joint_of[i];
        const int welded =
            j >= 0 && (d->joints[j].type == TLBF_JOINT_WELD || d->joints[j].n_coords == 0);
        if (b->mass < 0 || (b->mass == 0 && !welded && !(flags & TLBF_VALIDATE_KINEMATIC)))
            return fail_at(
                d, b->loc, err, TLBF_ENUMERIC, "bodies[%d] '%s': mass %g must be positive%s", i, n,
                b->mass,
                b->mass < 0 ? "" : " (a body that moves needs mass; weld it or give it a mass)");
        double lam[3];
        const int phys = tlbf_inertia_check(b->inertia, lam);
        if (phys < 0)
            return fail_at(d, b->loc, err, TLBF_ENUMERIC,
                           "bodies[%d] '%s': eigenvalues of the inertia failed", i, n);
        if (phys == 1)
            return fail_at(d, b->loc, err, TLBF_ENUMERIC,
                           "bodies[%d] '%s': inertia is not physical: principal moment %g < 0 "
                           "(principal moments %g %g %g)",
                           i, n, lam[0], lam[0], lam[1], lam[2]);
        if (phys == 2)
            return fail_at(d, b->loc, err, TLBF_ENUMERIC,
                           "bodies[%d] '%s': inertia is not physical: principal moments %g %g %g "
                           "violate the triangle inequality (%g + %g < %g)",
                           i, n, lam[0], lam[1], lam[2], lam[0], lam[1], lam[2]);
    }
    return TLBF_OK;
}

static int validate_joints(const tlbf_model_desc *d, int *joint_of, tlbf_error *err)
{
    char why[512];
    for (int i = 0; i < d->n_bodies; ++i)
        joint_of[i] = -1;
    for (int i = 0; i < d->n_joints; ++i) {
        const tlbf_joint_desc *j = &d->joints[i];
        const char *n = nm(j->name);
        if ((int)j->type < 0 || j->type >= TLBF_JOINT_TYPE_COUNT)
            return fail_at(d, j->loc, err, TLBF_EINVAL, "joints[%d] '%s': unknown joint type %d", i,
                           n, (int)j->type);
        if (j->parent < 0 || j->parent >= d->n_bodies)
            return fail_at(d, j->loc, err, TLBF_EINVAL,
                           "joints[%d] '%s': parent body index %d does not exist", i, n, j->parent);
        if (j->child < 0 || j->child >= d->n_bodies)
            return fail_at(d, j->loc, err, TLBF_EINVAL,
                           "joints[%d] '%s': child body index %d does not exist", i, n, j->child);
        if (j->child == 0)
            return fail_at(d, j->loc, err, TLBF_EINVAL,
                           "joints[%d] '%s': the ground cannot be a joint's child", i, n);
        if (j->child == j->parent)
            return fail_at(d, j->loc, err, TLBF_EINVAL,
                           "joints[%d] '%s': body '%s' is both parent and child", i, n,
                           nm(d->bodies[j->child].name));
        if (joint_of[j->child] >= 0)
            return fail_at(d, j->loc, err, TLBF_EINVAL,
                           "joints[%d] '%s': body '%s' is already the child of joint '%s' "
                           "(each body has one parent joint; close loops with constraints)",
                           i, n, nm(d->bodies[j->child].name),
                           nm(d->joints[joint_of[j->child]].name));
        joint_of[j->child] = i;
        if (!frame_finite(&j->in_parent) || !frame_finite(&j->in_child))
            return fail_at(d, j->loc, err, TLBF_ENUMERIC,
                           "joints[%d] '%s': frame offsets are not finite", i, n);
        const int want = joint_mobilities(j->type);
        if (j->n_coords < 0 || j->n_coords > 6 || (want >= 0 && j->n_coords != want))
            return fail_at(d, j->loc, err, TLBF_EINVAL,
                           "joints[%d] '%s': has %d coordinates, its type needs %d", i, n,
                           j->n_coords, want);
        for (int k = 0; k < j->n_coords; ++k) {
            const int c = j->coords[k];
            if (c < 0 || c >= d->n_coords)
                return fail_at(d, j->loc, err, TLBF_EINVAL,
                               "joints[%d] '%s': coordinate index %d does not exist", i, n, c);
            if (d->coords[c].joint != i)
                return fail_at(d, j->loc, err, TLBF_EINVAL,
                               "joints[%d] '%s': coordinate '%s' belongs to joint index %d", i, n,
                               nm(d->coords[c].name), d->coords[c].joint);
            for (int m = 0; m < k; ++m)
                if (j->coords[m] == c)
                    return fail_at(d, j->loc, err, TLBF_EINVAL,
                                   "joints[%d] '%s': coordinate '%s' listed twice", i, n,
                                   nm(d->coords[c].name));
        }
        if (j->type != TLBF_JOINT_CUSTOM) continue;
        static const char *const slot[6] = {"rotation1",    "rotation2",    "rotation3",
                                            "translation1", "translation2", "translation3"};
        for (int a = 0; a < 6; ++a) {
            const tlbf_axis_desc *ax = &j->axes[a];
            if (!finite3(ax->axis))
                return fail_at(d, j->loc, err, TLBF_ENUMERIC,
                               "joints[%d] '%s': %s axis is not finite", i, n, slot[a]);
            if (ax->n_coords < 0 || ax->n_coords > 6)
                return fail_at(d, j->loc, err, TLBF_EINVAL,
                               "joints[%d] '%s': %s has %d coordinates", i, n, slot[a],
                               ax->n_coords);
            const double len = sqrt(ax->axis[0] * ax->axis[0] + ax->axis[1] * ax->axis[1] +
                                    ax->axis[2] * ax->axis[2]);
            if (ax->n_coords > 0 && !(len > 0))
                return fail_at(d, j->loc, err, TLBF_EINVAL, "joints[%d] '%s': %s axis is zero", i,
                               n, slot[a]);
            for (int k = 0; k < ax->n_coords; ++k) {
                int found = 0;
                for (int m = 0; m < j->n_coords; ++m)
                    found |= j->coords[m] == ax->coords[k];
                if (!found)
                    return fail_at(d, j->loc, err, TLBF_EINVAL,
                                   "joints[%d] '%s': %s uses coordinate index %d, which is not one "
                                   "of the joint's coordinates",
                                   i, n, slot[a], ax->coords[k]);
            }
            int rc = check_function(&ax->function, ax->n_coords, why, sizeof why);
            if (rc != TLBF_OK)
                return fail_at(d, j->loc, err, rc, "joints[%d] '%s': %s: %s", i, n, slot[a], why);
        }
    }
    return TLBF_OK;
}

/* Every non-ground body has a parent joint and its parent chain reaches the
 * ground without a cycle. */
static int validate_tree(const tlbf_model_desc *d, const int *joint_of, tlbf_error *err)
{
    for (int i = 1; i < d->n_bodies; ++i)
        if (joint_of[i] < 0)
            return fail_at(
                d, d->bodies[i].loc, err, TLBF_EINVAL,
                "bodies[%d] '%s': no joint connects it to the model (not reachable from ground)", i,
                nm(d->bodies[i].name));
    for (int i = 1; i < d->n_bodies; ++i) {
        int b = i, steps = 0;
        while (b != 0 && steps <= d->n_bodies) {
            b = d->joints[joint_of[b]].parent;
            ++steps;
        }
        if (b != 0) {
            /* describe the cycle: walk it once from a body on it */
            char chain[600];
            int start = b, cur = b;
            int w0 = snprintf(chain, sizeof chain, "'%s'", nm(d->bodies[start].name));
            size_t len = w0 > 0 ? (size_t)w0 : 0;
            do {
                const tlbf_joint_desc *j = &d->joints[joint_of[cur]];
                int w = snprintf(chain + len, sizeof chain - len, " -%s-> '%s'", nm(j->name),
                                 nm(d->bodies[j->parent].name));
                if (w < 0 || (size_t)w >= sizeof chain - len) break;
                len += (size_t)w;
                cur = j->parent;
            } while (cur != start);
            return fail_at(
                d, d->bodies[i].loc, err, TLBF_EINVAL,
                "bodies[%d] '%s': cyclic joint graph, not reachable from ground (parent chain %s)",
                i, nm(d->bodies[i].name), chain);
        }
    }
    return TLBF_OK;
}

static int validate_coords(const tlbf_model_desc *d, tlbf_error *err)
{
    char why[512];
    for (int i = 0; i < d->n_coords; ++i) {
        const tlbf_coordinate_desc *c = &d->coords[i];
        const char *n = nm(c->name);
        if (c->joint < 0 || c->joint >= d->n_joints)
            return fail_at(d, c->loc, err, TLBF_EINVAL,
                           "coordinates[%d] '%s': joint index %d does not exist", i, n, c->joint);
        const tlbf_joint_desc *j = &d->joints[c->joint];
        int listed = 0;
        for (int k = 0; k < j->n_coords; ++k)
            listed |= j->coords[k] == i;
        if (!listed)
            return fail_at(d, c->loc, err, TLBF_EINVAL,
                           "coordinates[%d] '%s': not among the coordinates of its joint '%s'", i,
                           n, nm(j->name));
        if ((int)c->motion < 0 || c->motion > TLBF_MOTION_COUPLED)
            return fail_at(d, c->loc, err, TLBF_EINVAL,
                           "coordinates[%d] '%s': unknown motion type %d", i, n, (int)c->motion);
        if (!tlbf_all_finite(c->range, 2) || !isfinite(c->default_value) ||
            !isfinite(c->default_speed))
            return fail_at(
                d, c->loc, err, TLBF_ENUMERIC,
                "coordinates[%d] '%s': range, default_value or default_speed is not finite", i, n);
        if (c->range[0] > c->range[1])
            return fail_at(d, c->loc, err, TLBF_EINVAL,
                           "coordinates[%d] '%s': range [%g, %g] has min > max", i, n, c->range[0],
                           c->range[1]);
        /* also when clamped: the model would start outside its own range */
        if (c->default_value < c->range[0] || c->default_value > c->range[1]) {
            char v[32], lo[32], hi[32];
            tlbf_format_double(c->default_value, v, sizeof v);
            tlbf_format_double(c->range[0], lo, sizeof lo);
            tlbf_format_double(c->range[1], hi, sizeof hi);
            return fail_at(d, c->loc, err, TLBF_EINVAL,
                           "coordinates[%d] '%s': default_value %s is outside its range [%s, %s]",
                           i, n, v, lo, hi);
        }
    }
    for (int i = 0; i < d->n_couplings; ++i) {
        const tlbf_coupling_desc *c = &d->couplings[i];
        const char *n = nm(c->name);
        if (c->dependent < 0 || c->dependent >= d->n_coords)
            return fail_at(d, c->loc, err, TLBF_EINVAL,
                           "couplings[%d] '%s': dependent coordinate index %d does not exist", i, n,
                           c->dependent);
        if (c->n_independent < 1 || c->n_independent > 6)
            return fail_at(d, c->loc, err, TLBF_EINVAL,
                           "couplings[%d] '%s': %d independent coordinates (1..6 allowed)", i, n,
                           c->n_independent);
        for (int k = 0; k < c->n_independent; ++k) {
            const int q = c->independent[k];
            if (q < 0 || q >= d->n_coords)
                return fail_at(d, c->loc, err, TLBF_EINVAL,
                               "couplings[%d] '%s': independent coordinate index %d does not exist",
                               i, n, q);
            if (q == c->dependent)
                return fail_at(
                    d, c->loc, err, TLBF_EINVAL,
                    "couplings[%d] '%s': dependent coordinate '%s' is also among its independents",
                    i, n, nm(d->coords[q].name));
        }
        int rc = check_function(&c->function, c->n_independent, why, sizeof why);
        if (rc != TLBF_OK) return fail_at(d, c->loc, err, rc, "couplings[%d] '%s': %s", i, n, why);
        if (c->active)
            for (int k = 0; k < i; ++k)
                if (d->couplings[k].active && d->couplings[k].dependent == c->dependent)
                    return fail_at(d, c->loc, err, TLBF_EINVAL,
                                   "couplings[%d] '%s': coordinate '%s' is already the dependent "
                                   "of coupling '%s'",
                                   i, n, nm(d->coords[c->dependent].name),
                                   nm(d->couplings[k].name));
    }
    return TLBF_OK;
}

static int validate_wraps(const tlbf_model_desc *d, tlbf_error *err)
{
    static const char *const quadrants[] = {"all", "x", "-x", "y", "-y", "z", "-z"};
    for (int i = 0; i < d->n_wrap_objects; ++i) {
        const tlbf_wrap_object_desc *w = &d->wrap_objects[i];
        const char *n = nm(w->name);
        if (w->body < 0 || w->body >= d->n_bodies)
            return fail_at(d, w->loc, err, TLBF_EINVAL,
                           "wrap_objects[%d] '%s': body index %d does not exist", i, n, w->body);
        if (!frame_finite(&w->frame))
            return fail_at(d, w->loc, err, TLBF_ENUMERIC,
                           "wrap_objects[%d] '%s': frame is not finite", i, n);
        int qok = 0;
        if (memchr(w->quadrant, '\0', sizeof w->quadrant))
            for (size_t k = 0; k < sizeof quadrants / sizeof *quadrants; ++k)
                qok |= strcmp(w->quadrant, quadrants[k]) == 0;
        if (!qok)
            return fail_at(d, w->loc, err, TLBF_EINVAL,
                           "wrap_objects[%d] '%s': quadrant must be all, x, -x, y, -y, z or -z", i,
                           n);
        char fault[160];
        if (tlbf_wrap_object_size_fault(w, fault, sizeof fault))
            return fail_at(d, w->loc, err, TLBF_ENUMERIC, "wrap_objects[%d] '%s': %s", i, n, fault);
    }
    return TLBF_OK;
}

/* The numbers of muscle i: finite, and in range for its class (a path
 * actuator has only its optimal force, in max_isometric_force). */
static int validate_muscle_numbers(const tlbf_model_desc *d, int i, tlbf_error *err)
{
    const double half_pi = 1.57079632679489661923;
    const tlbf_muscle_desc *m = &d->muscles[i];
    const char *n = nm(m->name);
    static const char *const names[5] = {"max_isometric_force", "optimal_fiber_length",
                                         "tendon_slack_length", "pennation_angle",
                                         "max_contraction_velocity"};
    const double nums[5] = {m->max_isometric_force, m->optimal_fiber_length,
                            m->tendon_slack_length, m->pennation_angle,
                            m->max_contraction_velocity};
    for (int k = 0; k < 5; ++k)
        if (!isfinite(nums[k]))
            return fail_at(d, m->loc, err, TLBF_ENUMERIC, "muscles[%d] '%s': %s is not finite (%g)",
                           i, n, names[k], nums[k]);
    if (!tlbf_muscle_class_is_modelled(m->class_name))
        return fail_at(d, m->loc, err, TLBF_EUNSUPPORTED,
                       "muscles[%d] '%s': class '%s' is not modelled by tlbf (supported: %s)", i, n,
                       nm(m->class_name), tlbf_muscle_classes_supported());
    const int actuator = strcmp(m->class_name, "PathActuator") == 0;
    const char *bad = NULL, *rule = NULL;
    if (m->max_isometric_force < 0)
        bad = names[0], rule = ">= 0";
    else if (!actuator && !(m->optimal_fiber_length > 0))
        bad = names[1], rule = "> 0";
    else if (!actuator && m->tendon_slack_length < 0)
        bad = names[2], rule = ">= 0";
    else if (!actuator && !(m->pennation_angle >= 0 && m->pennation_angle < half_pi))
        bad = names[3], rule = "in [0, pi/2)";
    else if (!actuator && m->max_contraction_velocity < 0)
        bad = names[4], rule = ">= 0";
    for (int k = 0; bad && k < 5; ++k)
        if (bad == names[k])
            return fail_at(d, m->loc, err, TLBF_ENUMERIC, "muscles[%d] '%s': %s %g must be %s", i,
                           n, bad, nums[k], rule);
    for (int k = 0; k < m->n_params; ++k) {
        if (!m->params[k].name || !m->params[k].name[0])
            return fail_at(d, m->loc, err, TLBF_EINVAL, "muscles[%d] '%s': parameters[%d] has no name",
                           i, n, k);
        if (!isfinite(m->params[k].value))
            return fail_at(d, m->loc, err, TLBF_ENUMERIC,
                           "muscles[%d] '%s': parameter '%s' is not finite", i, n,
                           m->params[k].name);
    }
    char why[512];
    for (int k = 0; k < TLBF_MUSCLE_CURVE_COUNT; ++k) {
        int has;
        const tlbf_function *f = tlbf_muscle_curve_const(m, k, &has);
        int rc = has ? check_function(f, 1, why, sizeof why) : TLBF_OK;
        if (rc != TLBF_OK)
            return fail_at(d, m->loc, err, rc, "muscles[%d] '%s': curve %s: %s", i, n,
                           tlbf_muscle_curve_name(k), why);
    }
    return TLBF_OK;
}

/* Path point k of muscle i. */
static int validate_point(const tlbf_model_desc *d, int i, int k, tlbf_error *err)
{
    char why[512];
    const tlbf_muscle_desc *m = &d->muscles[i];
    const char *n = nm(m->name);
    const tlbf_path_point_desc *p = &m->points[k];
    const char *pn = nm(p->name);
    if (p->body < 0 || p->body >= d->n_bodies)
        return fail_at(d, p->loc, err, TLBF_EINVAL,
                       "muscles[%d] '%s': path_points[%d] '%s': body index %d does not exist", i, n,
                       k, pn, p->body);
    if (!finite3(p->location))
        return fail_at(d, p->loc, err, TLBF_ENUMERIC,
                       "muscles[%d] '%s': path_points[%d] '%s': location is not finite", i, n, k,
                       pn);
    if (p->type == TLBF_POINT_CONDITIONAL) {
        if (p->coordinate < 0 || p->coordinate >= d->n_coords)
            return fail_at(d, p->loc, err, TLBF_EINVAL,
                           "muscles[%d] '%s': path_points[%d] '%s': coordinate index %d "
                           "does not exist",
                           i, n, k, pn, p->coordinate);
        if (!tlbf_all_finite(p->range, 2) || p->range[0] > p->range[1])
            return fail_at(d, p->loc, err, TLBF_EINVAL,
                           "muscles[%d] '%s': path_points[%d] '%s': range [%g, %g] is not "
                           "finite with min <= max",
                           i, n, k, pn, p->range[0], p->range[1]);
    } else if (p->type == TLBF_POINT_MOVING) {
        for (int a = 0; a < 3; ++a) {
            const int q = p->moving_coordinate[a];
            if (q < -1 || q >= d->n_coords)
                return fail_at(d, p->loc, err, TLBF_EINVAL,
                               "muscles[%d] '%s': path_points[%d] '%s': %c coordinate "
                               "index %d does not exist",
                               i, n, k, pn, "xyz"[a], q);
            int rc = check_function(&p->moving_function[a], q >= 0 ? 1 : 0, why, sizeof why);
            if (rc != TLBF_OK)
                return fail_at(d, p->loc, err, rc, "muscles[%d] '%s': path_points[%d] '%s': %c: %s",
                               i, n, k, pn, "xyz"[a], why);
        }
    } else if (p->type != TLBF_POINT_FIXED) {
        return fail_at(d, p->loc, err, TLBF_EINVAL,
                       "muscles[%d] '%s': path_points[%d] '%s': unknown point type %d", i, n, k, pn,
                       (int)p->type);
    }
    return TLBF_OK;
}

/* Path wrap k of muscle i (its own line when the reader kept one). */
static int validate_path_wrap(const tlbf_model_desc *d, int i, int k, tlbf_error *err)
{
    const tlbf_muscle_desc *m = &d->muscles[i];
    const char *n = nm(m->name);
    const tlbf_path_wrap_desc *w = &m->wraps[k];
    const tlbf_source_loc loc = w->loc.line > 0 ? w->loc : m->loc;
    if (w->wrap_object < 0 || w->wrap_object >= d->n_wrap_objects)
        return fail_at(d, loc, err, TLBF_EINVAL,
                       "muscles[%d] '%s': path_wraps[%d]: wrap object index %d does not exist", i,
                       n, k, w->wrap_object);
    const char *meth = w->method ? w->method : "";
    if (tlbf_wrap_method_from_name(meth) < 0)
        return fail_at(d, loc, err, TLBF_EINVAL,
                       "muscles[%d] '%s': path_wraps[%d]: unknown method '%s' (hybrid, "
                       "midpoint, axial)",
                       i, n, k, meth);
    for (int e = 0; e < 2; ++e)
        if (w->range[e] != -1 && (w->range[e] < 1 || w->range[e] > m->n_points))
            return fail_at(d, loc, err, TLBF_EINVAL,
                           "muscles[%d] '%s': path_wraps[%d]: range %d %d outside the "
                           "path's points 1..%d (or -1)",
                           i, n, k, w->range[0], w->range[1], m->n_points);
    if (w->range[0] > 0 && w->range[1] > 0 && w->range[0] > w->range[1])
        return fail_at(d, loc, err, TLBF_EINVAL,
                       "muscles[%d] '%s': path_wraps[%d]: range %d %d is decreasing", i, n, k,
                       w->range[0], w->range[1]);
    return TLBF_OK;
}

static int validate_muscles(const tlbf_model_desc *d, tlbf_error *err)
{
    for (int i = 0; i < d->n_muscles; ++i) {
        const tlbf_muscle_desc *m = &d->muscles[i];
        int rc = validate_muscle_numbers(d, i, err);
        if (rc != TLBF_OK) return rc;
        if (m->n_points < 2)
            return fail_at(d, m->loc, err, TLBF_EINVAL,
                           "muscles[%d] '%s': a path needs at least 2 points, has %d", i,
                           nm(m->name), m->n_points);
        for (int k = 0; k < m->n_points; ++k)
            if ((rc = validate_point(d, i, k, err)) != TLBF_OK) return rc;
        for (int k = 0; k < m->n_wraps; ++k)
            if ((rc = validate_path_wrap(d, i, k, err)) != TLBF_OK) return rc;
    }
    return TLBF_OK;
}

int tlbf_model_desc_validate_ex(const tlbf_model_desc *d, int flags, tlbf_error *err)
{
    if (!d) return tlbf_error_set(err, TLBF_EINVAL, "model: NULL description");
    if (d->n_bodies < 1 || !d->bodies)
        return fail_at(d, no_loc, err, TLBF_EINVAL,
                       "model has no bodies (bodies[0] must be the ground)");
    if ((d->n_joints > 0 && !d->joints) || (d->n_coords > 0 && !d->coords) ||
        (d->n_couplings > 0 && !d->couplings) || (d->n_muscles > 0 && !d->muscles) ||
        (d->n_wrap_objects > 0 && !d->wrap_objects) || (d->n_meshes > 0 && !d->meshes) ||
        d->n_joints < 0 || d->n_coords < 0 || d->n_couplings < 0 || d->n_muscles < 0 ||
        d->n_wrap_objects < 0 || d->n_meshes < 0 || d->n_metadata < 0)
        return fail_at(d, no_loc, err, TLBF_EINVAL, "model: element counts and arrays disagree");
    if (!finite3(d->gravity))
        return fail_at(d, no_loc, err, TLBF_ENUMERIC, "gravity is not finite");
    for (int i = 0; i < d->n_metadata; ++i)
        if (!d->metadata_keys || !d->metadata_keys[i] || !d->metadata_keys[i][0])
            return fail_at(d, no_loc, err, TLBF_EINVAL, "metadata[%d] has no key", i);
    DUP_NAMES(bodies, n_bodies, "bodies")
    DUP_NAMES(joints, n_joints, "joints")
    DUP_NAMES(coords, n_coords, "coordinates")
    DUP_NAMES(couplings, n_couplings, "couplings")
    DUP_NAMES(muscles, n_muscles, "muscles")
    DUP_NAMES(wrap_objects, n_wrap_objects, "wrap_objects")
    int *joint_of = malloc((size_t)d->n_bodies * sizeof *joint_of);
    if (!joint_of) return tlbf_error_set(err, TLBF_ENOMEM, "model validation: out of memory");
    int rc = validate_joints(d, joint_of, err);
    if (rc == TLBF_OK) rc = validate_tree(d, joint_of, err);
    if (rc == TLBF_OK) rc = validate_bodies(d, flags, joint_of, err);
    free(joint_of);
    if (rc == TLBF_OK) rc = validate_coords(d, err);
    if (rc == TLBF_OK) rc = validate_wraps(d, err);
    if (rc == TLBF_OK) rc = validate_muscles(d, err);
    for (int i = 0; rc == TLBF_OK && i < d->n_meshes; ++i) {
        const tlbf_mesh_desc *m = &d->meshes[i];
        if (!m->file || !m->file[0])
            rc = fail_at(d, no_loc, err, TLBF_EINVAL, "meshes[%d]: no file", i);
        else if (m->frame_body < 0 || m->frame_body >= d->n_bodies)
            rc =
                fail_at(d, no_loc, err, TLBF_EINVAL,
                        "meshes[%d] '%s': body index %d does not exist", i, m->file, m->frame_body);
        else if (!finite3(m->scale) || !frame_finite(&m->offset))
            rc = fail_at(d, no_loc, err, TLBF_ENUMERIC,
                         "meshes[%d] '%s': scale or offset is not finite", i, m->file);
    }
    return rc;
}

int tlbf_model_desc_validate(const tlbf_model_desc *d, tlbf_error *err)
{
    return tlbf_model_desc_validate_ex(d, 0, err);
}
