/* osim_forces.c - the .osim reader's ForceSet: muscles and path actuators
 * with their geometry paths (fixed, conditional and moving points, path
 * wraps), curves and scalar parameters; other forces become notes
 * (docs/opensim-import.md). */
#include "osim_internal.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------- muscles */

static int coordinate_ref(osim_ctx *c, xmlNodePtr at, const char *ref, int *q)
{
    const char *nm = strrchr(ref, '/');
    nm = nm ? nm + 1 : ref;
    *q = tlbf_model_find_coordinate(c->d, nm);
    if (*q < 0)
        return osim_fail(c, at, TLBF_EINVAL, "<%s>: coordinate '%s' not found", osim_tag(at), ref);
    return 0;
}

/* The body and frame path point `point` of `muscle` is expressed in. */
static int point_frame(osim_ctx *c, xmlNodePtr pe, const char *muscle, const char *point,
                       int *body, tlbf_frame_desc *f)
{
    char ref[512];
    int found = 0, rc;
    memset(f, 0, sizeof *f);
    if ((rc = osim_get_string(c, pe, "body", ref, sizeof ref, &found))) return rc;
    if (found) {
        *body = tlbf_model_find_body(c->d, ref);
        if (*body < 0)
            return osim_fail(c, osim_child(pe, "body"), TLBF_EINVAL,
                             "muscle '%s': %s '%s': body '%s' not found", muscle, osim_tag(pe),
                             point, ref);
        return 0;
    }
    if ((rc = osim_get_string(c, pe, "socket_parent_frame", ref, sizeof ref, &found))) return rc;
    if (!found)
        return osim_fail(c, pe, TLBF_EINVAL, "<%s> names no body (body or socket_parent_frame)",
                         osim_tag(pe));
    return osim_frame_of_path(c, pe, osim_child(pe, "socket_parent_frame"), ref, 0, body, f);
}

/* Path point k of muscle m (appended to its points). */
static int read_path_point(osim_ctx *c, xmlNodePtr pe, tlbf_muscle_desc *m, int k)
{
    int rc, found = 0;
    const char *muscle = m->name;
    osim_use(pe);
    const char *t = osim_tag(pe);
    char nm[256];
    osim_name_of(pe, nm, sizeof nm);
    if (!nm[0] || !strcmp(nm, "default")) snprintf(nm, sizeof nm, "%.200s-P%d", muscle, k + 1);
    /* type and body are decided below */
    const int pi = tlbf_muscle_add_point(m, nm, TLBF_POINT_FIXED, -1, c->err);
    if (pi < 0) return pi;
    tlbf_path_point_desc *p = &m->points[pi];
    p->loc.line = (int)xmlGetLineNo(pe);
    tlbf_frame_desc f;
    if ((rc = point_frame(c, pe, muscle, nm, &p->body, &f))) return rc;
    double loc[3] = {0, 0, 0};
    if ((rc = osim_get_numbers(c, pe, "location", loc, 3, NULL))) return rc;
    if (!strcmp(t, "PathPoint") || !strcmp(t, "ConditionalPathPoint")) {
        osim_frame_apply(&f, loc, p->location);
        if (!strcmp(t, "PathPoint")) {
            p->type = TLBF_POINT_FIXED;
            return 0;
        }
        p->type = TLBF_POINT_CONDITIONAL;
        char ref[512];
        if ((rc = osim_get_string(c, pe, "coordinate", ref, sizeof ref, &found))) return rc;
        if (!found && (rc = osim_get_string(c, pe, "socket_coordinate", ref, sizeof ref, &found)))
            return rc;
        if (!found || !ref[0])
            return osim_fail(c, pe, TLBF_EINVAL, "ConditionalPathPoint '%s' names no coordinate",
                             nm);
        if ((rc = coordinate_ref(c, pe, ref, &p->coordinate)) ||
            (rc = osim_get_numbers(c, pe, "range", p->range, 2, NULL)))
            return rc;
        return 0;
    }
    if (strcmp(t, "MovingPathPoint"))
        return osim_fail(c, pe, TLBF_EUNSUPPORTED,
                         "muscle '%s': path point type <%s> is not supported (PathPoint, "
                         "ConditionalPathPoint, MovingPathPoint are)",
                         muscle, t);
    p->type = TLBF_POINT_MOVING;
    static const char *const fn[3] = {"x_location", "y_location", "z_location"};
    static const char *const cn[3] = {"x_coordinate", "y_coordinate", "z_coordinate"};
    static const char *const sn[3] = {"socket_x_coordinate", "socket_y_coordinate",
                                      "socket_z_coordinate"};
    int rotated = f.rotation_xyz[0] != 0.0 || f.rotation_xyz[1] != 0.0 || f.rotation_xyz[2] != 0.0;
    for (int a = 0; a < 3; ++a) {
        char ref[512];
        if ((rc = osim_get_string(c, pe, cn[a], ref, sizeof ref, &found))) return rc;
        if (!found && (rc = osim_get_string(c, pe, sn[a], ref, sizeof ref, &found))) return rc;
        int has_coord = found && ref[0];
        xmlNodePtr fe = osim_function_elem(c, pe, fn[a], &rc);
        if (rc) return rc;
        if (fe && !has_coord && strcmp(osim_tag(fe), "Constant"))
            return osim_fail(c, pe, TLBF_EINVAL,
                             "muscle '%s': MovingPathPoint '%s': %s is a function but no %s "
                             "names its coordinate",
                             muscle, nm, fn[a], cn[a]);
        if (fe && has_coord) {
            if ((rc = coordinate_ref(c, pe, ref, &p->moving_coordinate[a]))) return rc;
            if ((rc = osim_parse_function(c, fe, 1, &p->moving_function[a], 0))) return rc;
        } else {
            /* no function (or no coordinate): the location stays at <location> */
            if (fe) osim_use_tree(fe);
            p->moving_coordinate[a] = -1;
            if ((rc = tlbf_function_make_constant(&p->moving_function[a], loc[a], c->err)))
                return rc;
        }
    }
    if (!osim_is_identity_frame(&f)) {
        if (rotated)
            return osim_fail(c, pe, TLBF_EUNSUPPORTED,
                             "MovingPathPoint '%s': its frame is rotated relative to its body; "
                             "not supported",
                             nm);
        for (int a = 0; a < 3; ++a)
            if (osim_function_shift(&p->moving_function[a], f.translation[a]))
                return osim_fail(c, pe, TLBF_EUNSUPPORTED,
                                 "MovingPathPoint '%s': cannot offset its function", nm);
    }
    for (int a = 0; a < 3; ++a)
        p->location[a] =
            tlbf_function_value(&p->moving_function[a],
                                (double[]){p->moving_coordinate[a] >= 0
                                               ? c->d->coords[p->moving_coordinate[a]].default_value
                                               : 0.0});
    return 0;
}

static int read_path(osim_ctx *c, xmlNodePtr gp, tlbf_muscle_desc *m)
{
    osim_use(gp);
    int rc;
    xmlNodePtr pps = osim_child(gp, "PathPointSet");
    if (!pps)
        return osim_fail(c, gp, TLBF_EINVAL, "muscle '%s': GeometryPath has no PathPointSet",
                         m->name);
    xmlNodePtr objs = osim_objects_of(pps);
    int n = 0;
    for (xmlNodePtr pe = osim_first_elem(objs); pe; pe = osim_next_elem(pe))
        ++n;
    if (n < 2)
        return osim_fail(c, pps, TLBF_EINVAL, "muscle '%s': a path needs at least 2 points, has %d",
                         m->name, n);
    for (xmlNodePtr pe = osim_first_elem(objs); pe; pe = osim_next_elem(pe))
        if ((rc = read_path_point(c, pe, m, m->n_points))) return rc;
    xmlNodePtr pws = osim_child(gp, "PathWrapSet");
    if (pws) {
        xmlNodePtr wobjs = osim_objects_of(pws);
        for (xmlNodePtr we = osim_first_elem(wobjs); we; we = osim_next_elem(we)) {
            if (!osim_tag_is(we, "PathWrap"))
                return osim_fail(c, we, TLBF_EUNSUPPORTED, "muscle '%s': <%s> in a PathWrapSet",
                                 m->name, osim_tag(we));
            const int line = (int)xmlGetLineNo(we);
            osim_use(we);
            char on[256], meth[64];
            int found = 0;
            if ((rc = osim_get_string(c, we, "wrap_object", on, sizeof on, &found))) return rc;
            const int wo = tlbf_model_find_wrap_object(c->d, on);
            if (wo < 0)
                return osim_fail(c, we, TLBF_EINVAL,
                                 "muscle '%s': PathWrap names wrap object '%s', which the model "
                                 "does not have",
                                 m->name, on);
            if ((rc = osim_get_string(c, we, "method", meth, sizeof meth, &found))) return rc;
            for (char *p = meth; *p; ++p)
                *p = (char)tolower((unsigned char)*p);
            if (meth[0] && strcmp(meth, "hybrid") && strcmp(meth, "midpoint") &&
                strcmp(meth, "axial"))
                return osim_fail(c, we, TLBF_EINVAL,
                                 "muscle '%s': wrap method '%s' is not hybrid, midpoint or axial",
                                 m->name, meth);
            double r[2] = {-1, -1};
            if ((rc = osim_get_numbers(c, we, "range", r, 2, NULL))) return rc;
            for (int i = 0; i < 2; ++i) {
                if (r[i] != floor(r[i]) || r[i] < -1 || r[i] > m->n_points)
                    return osim_fail(c, we, TLBF_EINVAL,
                                     "muscle '%s': wrap range %g %g is not -1 -1 or a range of its "
                                     "%d points",
                                     m->name, r[0], r[1], m->n_points);
            }
            const int wi = tlbf_muscle_add_wrap(m, wo, meth, (int)r[0], (int)r[1], c->err);
            if (wi < 0) return wi;
            m->wraps[wi].loc.line = line;
        }
    }
    return 0;
}

static int is_numeric_scalar(xmlNodePtr p, double *v)
{
    if (osim_first_elem(p)) return 0;
    char *s = osim_text_of(p);
    if (!s) return 0;
    double tmp[2];
    int n = osim_parse_numbers(s, tmp, 2, NULL);
    free(s);
    if (n != 1 || !isfinite(tmp[0])) return 0;
    *v = tmp[0];
    return 1;
}

static int add_param(osim_ctx *c, tlbf_muscle_desc *m, const char *name, double v)
{
    for (int i = 0; i < m->n_params; ++i)
        if (!strcmp(m->params[i].name, name)) return 0; /* the muscle's own value came first */
    const int rc = tlbf_muscle_add_param(m, name, v, c->err);
    return rc < 0 ? rc : 0;
}

/* The curve properties of OpenSim <= 3 muscles (a function inside), in the
 * order of tlbf_muscle_curve. */
static const char *const curve_props[TLBF_MUSCLE_CURVE_COUNT] = {
    "active_force_length_curve", "passive_force_length_curve", "tendon_force_length_curve",
    "force_velocity_curve"};

/* The curves a muscle or its class's <defaults> gives (the muscle's own
 * first: osim_get_function looks there before <defaults>). */
static int muscle_curves(osim_ctx *c, xmlNodePtr me, tlbf_muscle_desc *m)
{
    for (int k = 0; k < TLBF_MUSCLE_CURVE_COUNT; ++k) {
        int *has = NULL, rc;
        tlbf_function *f = tlbf_muscle_curve(m, k, &has);
        /* a bad curve's message names its own file:line and element */
        if ((rc = osim_get_function(c, me, curve_props[k], 1, f, has))) return rc;
    }
    return 0;
}

/* An object property of numbers only (OpenSim 4's curve objects, which
 * carry parameters, not knots): each number becomes the parameter
 * "Object.property". Returns 1 when p was such an object; an empty one
 * (<ActiveForceLengthCurve/>: all OpenSim's defaults) adds nothing. */
static int object_params(osim_ctx *c, xmlNodePtr p, tlbf_muscle_desc *m, int *rc)
{
    double v;
    *rc = 0;
    if (!osim_first_elem(p)) { /* no objects: empty, or text that is no number */
        char *s = osim_text_of(p);
        int blank = 1;
        for (const char *q = s ? s : ""; *q; ++q)
            blank &= isspace((unsigned char)*q) != 0;
        free(s);
        return blank;
    }
    for (xmlNodePtr k = osim_first_elem(p); k; k = osim_next_elem(k))
        if (!is_numeric_scalar(k, &v)) return 0;
    for (xmlNodePtr k = osim_first_elem(p); k; k = osim_next_elem(k)) {
        char key[512];
        is_numeric_scalar(k, &v);
        snprintf(key, sizeof key, "%.250s.%.250s", osim_tag(p), osim_tag(k));
        if ((*rc = add_param(c, m, key, v))) return 1;
    }
    return 1;
}

/* Scalar properties and unmapped objects of a muscle (holder: the muscle or
 * its <defaults> object). */
static int muscle_properties(osim_ctx *c, xmlNodePtr me, xmlNodePtr holder, tlbf_muscle_desc *m)
{
    static const char *const mapped[] = {"max_isometric_force",
                                         "optimal_fiber_length",
                                         "tendon_slack_length",
                                         "pennation_angle",
                                         "pennation_angle_at_optimal",
                                         "max_contraction_velocity",
                                         "GeometryPath",
                                         "isDisabled",
                                         "appliesForce",
                                         "active_force_length_curve",
                                         "passive_force_length_curve",
                                         "tendon_force_length_curve",
                                         "force_velocity_curve"};
    /* display or bookkeeping only */
    static const char *const cosmetic[] = {"Appearance", "groups", "display_preference"};
    for (xmlNodePtr p = osim_first_elem(holder); p; p = osim_next_elem(p)) {
        int skip = 0;
        for (size_t i = 0; i < sizeof mapped / sizeof mapped[0]; ++i)
            if (!strcmp(osim_tag(p), mapped[i])) skip = 1;
        for (size_t i = 0; i < sizeof cosmetic / sizeof cosmetic[0]; ++i)
            if (!strcmp(osim_tag(p), cosmetic[i])) skip = 1, osim_use_tree(p);
        if (skip) continue;
        osim_use_tree(p);
        double v;
        if (is_numeric_scalar(p, &v)) {
            if (!strcmp(m->class_name, "PathActuator") && !strcmp(osim_tag(p), "optimal_force"))
                continue;
            int rc = add_param(c, m, osim_tag(p), v);
            if (rc) return rc;
        } else {
            int rc;
            if (object_params(c, p, m, &rc)) {
                if (rc) return rc;
                continue;
            }
            char key[256];
            snprintf(key, sizeof key, "%s/%s", osim_tag(me), osim_tag(p));
            rc = osim_add_note(c, key, p,
                               "<%s> of %s muscles not imported (neither a number, a curve "
                               "nor an object of numbers)",
                               osim_tag(p), osim_tag(me));
            if (rc) return rc;
        }
    }
    return 0;
}

static int read_muscle(osim_ctx *c, xmlNodePtr me, xmlNodePtr gp)
{
    tlbf_model_desc *d = c->d;
    char nm[256];
    osim_name_of(me, nm, sizeof nm);
    if (!nm[0]) return osim_fail(c, me, TLBF_EINVAL, "<%s> has no name", osim_tag(me));
    int disabled = 0, applies = 1, rc;
    if ((rc = osim_get_bool(c, me, "isDisabled", &disabled, NULL)) ||
        (rc = osim_get_bool(c, me, "appliesForce", &applies, NULL)))
        return rc;
    if (disabled || !applies) {
        osim_use_tree(me);
        return osim_add_note(c, "disabled-muscle", me, "disabled %s '%s' not imported",
                             osim_tag(me), nm);
    }
    osim_use(me);
    if (!tlbf_muscle_class_is_modelled(osim_tag(me)))
        return osim_fail(c, me, TLBF_EUNSUPPORTED,
                         "muscle '%s': class '%s' is not modelled by tlbf (supported: %s)", nm,
                         osim_tag(me), tlbf_muscle_classes_supported());
    if (tlbf_model_find_muscle(d, nm) >= 0)
        return osim_fail(c, me, TLBF_EINVAL, "muscle name '%s' is used twice", nm);
    const int mi = tlbf_model_add_muscle(d, nm, osim_tag(me), c->err);
    if (mi < 0) return mi;
    tlbf_muscle_desc *m = &d->muscles[mi];
    m->loc.line = (int)xmlGetLineNo(me);
    int is_pa = !strcmp(osim_tag(me), "PathActuator");
    if (is_pa) {
        m->max_isometric_force = 1.0; /* OpenSim's default optimal_force */
        if ((rc = osim_get_numbers(c, me, "optimal_force", &m->max_isometric_force, 1, NULL)))
            return rc;
    } else {
        static const char *const req[3] = {"max_isometric_force", "optimal_fiber_length",
                                           "tendon_slack_length"};
        double *dst[3] = {&m->max_isometric_force, &m->optimal_fiber_length,
                          &m->tendon_slack_length};
        for (int i = 0; i < 3; ++i)
            if ((rc = osim_get_required(c, me, req[i], dst[i], 1))) return rc;
        int found = 0;
        if ((rc = osim_get_numbers(c, me, "pennation_angle_at_optimal", &m->pennation_angle, 1,
                                   &found)))
            return rc;
        if (!found &&
            (rc = osim_get_numbers(c, me, "pennation_angle", &m->pennation_angle, 1, NULL)))
            return rc;
        m->max_contraction_velocity = 10.0; /* OpenSim's default */
        if ((rc = osim_get_numbers(c, me, "max_contraction_velocity", &m->max_contraction_velocity,
                                   1, NULL)))
            return rc;
    }
    if ((rc = read_path(c, gp, m))) return rc;
    if ((rc = muscle_curves(c, me, m))) return rc;
    if ((rc = muscle_properties(c, me, me, m))) return rc;
    if (c->defaults) {
        xmlNodePtr def = osim_child(c->defaults, osim_tag(me));
        if (def && (rc = muscle_properties(c, me, def, m))) return rc;
    }
    return 0;
}

/* Forces along a path that are not actuators: imported as notes, not as
 * muscles (a muscle class tlbf does not model is an error instead). */
static int is_passive_path_force(const char *tag)
{
    return !strcmp(tag, "Ligament") || !strcmp(tag, "PathSpring") ||
        !strcmp(tag, "Blankevoort1991Ligament");
}

int osim_read_forces(osim_ctx *c)
{
    xmlNodePtr objs = osim_objects_of(osim_child(c->model, "ForceSet"));
    for (xmlNodePtr e = osim_first_elem(objs); e; e = osim_next_elem(e)) {
        xmlNodePtr gp = osim_child(e, "GeometryPath");
        int rc;
        if (gp && is_passive_path_force(osim_tag(e))) {
            osim_use_tree(e);
            if ((rc = osim_add_note(c, osim_tag(e), e,
                                    "<%s> ignored (a passive path force, not a muscle: tlbf does "
                                    "not apply it)",
                                    osim_tag(e))))
                return rc;
        } else if (gp) {
            if ((rc = read_muscle(c, e, gp))) return rc;
        } else {
            osim_use_tree(e);
            if ((rc = osim_add_note(c, osim_tag(e), e,
                                    "<%s> ignored (a force element that is not a muscle or path "
                                    "actuator: tlbf does not apply it)",
                                    osim_tag(e))))
                return rc;
        }
    }
    return 0;
}
