/* model_report.c - the model summary (text and JSON) that `tlbf info` and
 * `tlbf demo` print, and the JSON printer the subcommands share. */
#include "model_report.h"

#include <stdlib.h>
#include <string.h>

static const char *joint_type_name(tlbf_joint_type t)
{
    const char *name = tlbf_joint_type_name(t);
    return name ? name : "unknown";
}

static const char *motion_name(tlbf_motion_type m)
{
    return m == TLBF_MOTION_TRANSLATIONAL ? "translational"
        : m == TLBF_MOTION_COUPLED        ? "coupled"
                                          : "rotational";
}

/* counts from the system when built, else from the description */
static void counts(const tlbf_model_desc *d, const tlbf_system *sys, int *n, int *nc)
{
    if (sys) {
        *n = tlbf_system_n(sys);
        *nc = tlbf_system_nc(sys);
    } else {
        *n = tlbf_model_unlocked_coordinates(d);
        *nc = *n - tlbf_model_dof(d);
    }
}

static int coupling_of(const tlbf_model_desc *d, int coord)
{
    for (int c = 0; c < d->n_couplings; ++c)
        if (d->couplings[c].active && d->couplings[c].dependent == coord) return c;
    return -1;
}

static json_t *vec_json(const double *v, int n)
{
    json_t *a = json_array();
    for (int i = 0; i < n; ++i)
        json_array_append_new(a, json_real(v[i]));
    return a;
}

json_t *tlbf_cli_info_json(const tlbf_model_desc *d, const char *variant, const tlbf_system *sys,
                           const char *build_error)
{
    int n = 0, nc = 0;
    counts(d, sys, &n, &nc);
    json_t *o = json_object();
    json_object_set_new(o, "name", json_string(d->name ? d->name : ""));
    json_object_set_new(o, "source", json_string(d->source ? d->source : ""));
    if (variant) json_object_set_new(o, "variant", json_string(variant));
    json_object_set_new(o, "gravity", vec_json(d->gravity, 3));

    json_t *bodies = json_array();
    double total = 0;
    for (int b = 0; b < d->n_bodies; ++b) {
        const tlbf_body_desc *bd = &d->bodies[b];
        json_t *x = json_object();
        json_object_set_new(x, "name", json_string(bd->name));
        json_object_set_new(x, "mass", json_real(bd->mass));
        json_object_set_new(x, "mass_center", vec_json(bd->mass_center, 3));
        json_object_set_new(x, "inertia", vec_json(bd->inertia, 6));
        if (sys)
            json_object_set_new(x, "kinematic_only",
                                json_boolean(tlbf_system_body_is_kinematic(sys, b)));
        json_array_append_new(bodies, x);
        if (b > 0) total += bd->mass;
    }
    json_object_set_new(o, "bodies", bodies);
    json_object_set_new(o, "total_mass", json_real(total));

    json_t *joints = json_array();
    for (int j = 0; j < d->n_joints; ++j) {
        const tlbf_joint_desc *jd = &d->joints[j];
        json_t *x = json_object(), *cs = json_array();
        json_object_set_new(x, "name", json_string(jd->name));
        json_object_set_new(x, "type", json_string(joint_type_name(jd->type)));
        json_object_set_new(x, "parent", json_string(d->bodies[jd->parent].name));
        json_object_set_new(x, "child", json_string(d->bodies[jd->child].name));
        for (int k = 0; k < jd->n_coords; ++k)
            json_array_append_new(cs, json_string(d->coords[jd->coords[k]].name));
        json_object_set_new(x, "coordinates", cs);
        json_array_append_new(joints, x);
    }
    json_object_set_new(o, "joints", joints);

    json_t *coords = json_array();
    for (int i = 0; i < d->n_coords; ++i) {
        const tlbf_coordinate_desc *c = &d->coords[i];
        json_t *x = json_object();
        json_object_set_new(x, "name", json_string(c->name));
        json_object_set_new(x, "joint", json_string(d->joints[c->joint].name));
        json_object_set_new(x, "motion", json_string(motion_name(c->motion)));
        json_object_set_new(x, "range", vec_json(c->range, 2));
        json_object_set_new(x, "default", json_real(c->default_value));
        json_object_set_new(x, "default_speed", json_real(c->default_speed));
        json_object_set_new(x, "locked", json_boolean(c->locked));
        json_object_set_new(x, "clamped", json_boolean(c->clamped));
        int cp = c->locked ? -1 : coupling_of(d, i);
        json_object_set_new(x, "dependent", json_boolean(cp >= 0));
        if (cp >= 0) json_object_set_new(x, "coupling", json_string(d->couplings[cp].name));
        if (sys) {
            int si = tlbf_system_coordinate_of_desc(sys, i);
            json_object_set_new(x, "system_index", si >= 0 ? json_integer(si) : json_null());
        }
        json_array_append_new(coords, x);
    }
    json_object_set_new(o, "coordinates", coords);

    json_t *couplings = json_array();
    for (int c = 0; c < d->n_couplings; ++c) {
        const tlbf_coupling_desc *cp = &d->couplings[c];
        json_t *x = json_object(), *ind = json_array();
        json_object_set_new(x, "name", json_string(cp->name));
        json_object_set_new(x, "dependent", json_string(d->coords[cp->dependent].name));
        for (int k = 0; k < cp->n_independent; ++k)
            json_array_append_new(ind, json_string(d->coords[cp->independent[k]].name));
        json_object_set_new(x, "independent", ind);
        json_object_set_new(x, "active", json_boolean(cp->active));
        json_array_append_new(couplings, x);
    }
    json_object_set_new(o, "couplings", couplings);

    json_object_set_new(o, "n", json_integer(n));
    json_object_set_new(o, "constraints", json_integer(nc));
    json_object_set_new(o, "dof", json_integer(n - nc));
    json_object_set_new(o, "muscles", json_integer(d->n_muscles));
    json_t *mn = json_array();
    for (int m = 0; m < d->n_muscles; ++m)
        json_array_append_new(mn, json_string(d->muscles[m].name));
    json_object_set_new(o, "muscle_names", mn);
    json_object_set_new(o, "muscle_details", tlbf_cli_muscles_json(d));
    json_object_set_new(o, "wrap_objects", json_integer(d->n_wrap_objects));

    json_t *s = json_object();
    json_object_set_new(s, "built", json_boolean(sys != NULL));
    if (sys) {
        json_object_set_new(s, "kinematic_only_bodies",
                            json_integer(tlbf_system_n_kinematic_bodies(sys)));
        json_t *notes = json_array();
        const tlbf_notes *nt = tlbf_system_notes(sys);
        for (int i = 0; i < nt->count; ++i)
            json_array_append_new(notes, json_string(nt->lines[i]));
        json_object_set_new(s, "notes", notes);
    } else if (build_error) {
        json_object_set_new(s, "error", json_string(build_error));
    }
    json_object_set_new(o, "system", s);
    return o;
}

void tlbf_cli_info_text(FILE *out, const tlbf_model_desc *d, const char *variant,
                        const tlbf_system *sys, const char *build_error, int brief)
{
    int n = 0, nc = 0;
    counts(d, sys, &n, &nc);
    int locked = 0;
    for (int i = 0; i < d->n_coords; ++i)
        locked += d->coords[i].locked;
    double total = 0;
    for (int b = 1; b < d->n_bodies; ++b)
        total += d->bodies[b].mass;
    fprintf(out, "model: %s%s%s%s (%s)\n", d->name, variant ? " [variant " : "",
            variant ? variant : "", variant ? "]" : "", d->source ? d->source : "");
    fprintf(out, "  bodies: %d besides ground (total mass %.6g kg)", d->n_bodies - 1, total);
    if (sys && tlbf_system_n_kinematic_bodies(sys))
        fprintf(out, ", %d kinematic-only", tlbf_system_n_kinematic_bodies(sys));
    fprintf(out, "\n");
    if (!brief) {
        for (int b = 1; b < d->n_bodies; ++b) {
            int j = -1;
            for (int k = 0; k < d->n_joints; ++k)
                if (d->joints[k].child == b) j = k;
            fprintf(out, "    %-24s %10.6g kg  on %-9s joint %-20s to %s%s\n", d->bodies[b].name,
                    d->bodies[b].mass, j >= 0 ? joint_type_name(d->joints[j].type) : "?",
                    j >= 0 ? d->joints[j].name : "?",
                    j >= 0 ? d->bodies[d->joints[j].parent].name : "?",
                    sys && tlbf_system_body_is_kinematic(sys, b) ? "  (kinematic-only)" : "");
        }
    }
    fprintf(out, "  joints: %d\n", d->n_joints);
    fprintf(out, "  coordinates: %d (%d locked)\n", d->n_coords, locked);
    if (!brief) {
        for (int i = 0; i < d->n_coords; ++i) {
            const tlbf_coordinate_desc *c = &d->coords[i];
            int cp = c->locked ? -1 : coupling_of(d, i);
            fprintf(out, "    %-24s %-18s [%9.4f, %9.4f] default %8.4f%s", c->name,
                    d->joints[c->joint].name, c->range[0], c->range[1], c->default_value,
                    c->locked ? "  locked" : "");
            if (cp >= 0) fprintf(out, "  = f(");
            for (int k = 0; cp >= 0 && k < d->couplings[cp].n_independent; ++k)
                fprintf(out, "%s%s", k ? ", " : "",
                        d->coords[d->couplings[cp].independent[k]].name);
            fprintf(out, "%s\n", cp >= 0 ? ")" : "");
        }
    }
    fprintf(out, "  system coordinates n: %d\n", n);
    fprintf(out, "  constraints m_C: %d\n", nc);
    fprintf(out, "  independent degrees of freedom n - m_C: %d\n", n - nc);
    fprintf(out, "  muscles: %d, wrap objects: %d\n", d->n_muscles, d->n_wrap_objects);
    if (!brief && d->n_muscles) {
        fprintf(out, "   ");
        for (int m = 0; m < d->n_muscles; ++m)
            fprintf(out, " %s", d->muscles[m].name);
        fprintf(out, "\n");
        tlbf_cli_muscles_text(out, d);
    }
    if (!sys && build_error) fprintf(out, "  dynamics: not available: %s\n", build_error);
}

/* ------------------------------------------------------ muscle listing */

static const char *point_type_name(tlbf_path_point_type t)
{
    return t == TLBF_POINT_CONDITIONAL ? "conditional" : t == TLBF_POINT_MOVING ? "moving" : "fixed";
}

static const char *wrap_type_name(tlbf_wrap_type t)
{
    return t == TLBF_WRAP_CYLINDER ? "cylinder"
        : t == TLBF_WRAP_ELLIPSOID ? "ellipsoid"
        : t == TLBF_WRAP_TORUS     ? "torus"
                                   : "sphere";
}

static const char *body_name(const tlbf_model_desc *d, int b)
{
    return b >= 0 && b < d->n_bodies ? d->bodies[b].name : "?";
}

static const char *coord_name(const tlbf_model_desc *d, int c)
{
    return c >= 0 && c < d->n_coords ? d->coords[c].name : "?";
}

/* Where a muscle's curves come from: the file (given curves) or the muscle
 * model's own, built from its parameters (docs/muscles.md). */
static const char *curves_source(const tlbf_muscle_desc *m)
{
    const int given = m->has_active_force_length + m->has_passive_force_length +
        m->has_tendon_force_length + m->has_force_velocity;
    return given == 4 ? "file" : given ? "file+model" : "model";
}

/* Which of the four curves the file gives, by their native JSON names. */
static json_t *curves_json(const tlbf_muscle_desc *m)
{
    json_t *o = json_object();
    for (int k = 0; k < TLBF_MUSCLE_CURVE_COUNT; ++k) {
        int has = 0;
        tlbf_muscle_curve_const(m, k, &has);
        json_object_set_new(o, tlbf_muscle_curve_name(k), json_string(has ? "file" : "model"));
    }
    return o;
}

/* The wrap's size in words, as OpenSim names the properties. */
static void wrap_size_text(const tlbf_wrap_object_desc *w, char *buf, size_t size)
{
    switch (w->type) {
    case TLBF_WRAP_CYLINDER:
        snprintf(buf, size, "radius %.6g m, length %.6g m", w->radius, w->length);
        break;
    case TLBF_WRAP_ELLIPSOID:
        snprintf(buf, size, "radii %.6g %.6g %.6g m", w->radii[0], w->radii[1], w->radii[2]);
        break;
    case TLBF_WRAP_TORUS:
        snprintf(buf, size, "inner radius %.6g m, outer radius %.6g m", w->inner_radius,
                 w->outer_radius);
        break;
    default:
        snprintf(buf, size, "radius %.6g m", w->radius);
    }
}

static json_t *point_json(const tlbf_model_desc *d, const tlbf_path_point_desc *p)
{
    json_t *x = json_object();
    json_object_set_new(x, "name", json_string(p->name ? p->name : ""));
    json_object_set_new(x, "type", json_string(point_type_name(p->type)));
    json_object_set_new(x, "body", json_string(body_name(d, p->body)));
    if (p->type == TLBF_POINT_MOVING) {
        json_t *mc = json_array();
        for (int k = 0; k < 3; ++k)
            json_array_append_new(mc, p->moving_coordinate[k] >= 0
                                          ? json_string(coord_name(d, p->moving_coordinate[k]))
                                          : json_null());
        json_object_set_new(x, "moving_coordinates", mc);
    } else {
        json_object_set_new(x, "location", vec_json(p->location, 3));
    }
    if (p->type == TLBF_POINT_CONDITIONAL) {
        json_object_set_new(x, "coordinate", json_string(coord_name(d, p->coordinate)));
        json_object_set_new(x, "range", vec_json(p->range, 2));
    }
    return x;
}

static json_t *wrap_json(const tlbf_model_desc *d, const tlbf_path_wrap_desc *pw)
{
    json_t *x = json_object();
    const int ok = pw->wrap_object >= 0 && pw->wrap_object < d->n_wrap_objects;
    const tlbf_wrap_object_desc *w = ok ? &d->wrap_objects[pw->wrap_object] : NULL;
    json_object_set_new(x, "object", json_string(w ? w->name : "?"));
    if (w) {
        json_object_set_new(x, "type", json_string(wrap_type_name(w->type)));
        json_object_set_new(x, "body", json_string(body_name(d, w->body)));
        json_object_set_new(x, "quadrant", json_string(w->quadrant));
        json_object_set_new(x, "active", json_boolean(w->active));
        if (w->type == TLBF_WRAP_CYLINDER || w->type == TLBF_WRAP_SPHERE)
            json_object_set_new(x, "radius", json_real(w->radius));
        if (w->type == TLBF_WRAP_CYLINDER) json_object_set_new(x, "length", json_real(w->length));
        if (w->type == TLBF_WRAP_ELLIPSOID) json_object_set_new(x, "radii", vec_json(w->radii, 3));
        if (w->type == TLBF_WRAP_TORUS) {
            json_object_set_new(x, "inner_radius", json_real(w->inner_radius));
            json_object_set_new(x, "outer_radius", json_real(w->outer_radius));
        }
    }
    json_object_set_new(x, "method",
                        json_string(pw->method && pw->method[0] ? pw->method : "hybrid"));
    json_t *r = json_array();
    if (pw->range[0] >= 0) {
        json_array_append_new(r, json_integer(pw->range[0]));
        json_array_append_new(r, json_integer(pw->range[1]));
    }
    json_object_set_new(x, "range", r); /* OpenSim's 1-based point range; [] = the whole path */
    return x;
}

json_t *tlbf_cli_muscles_json(const tlbf_model_desc *d)
{
    json_t *a = json_array();
    for (int i = 0; i < d->n_muscles; ++i) {
        const tlbf_muscle_desc *m = &d->muscles[i];
        json_t *x = json_object(), *params = json_object(), *pts = json_array(),
               *wraps = json_array();
        json_object_set_new(x, "name", json_string(m->name));
        json_object_set_new(x, "class", json_string(m->class_name ? m->class_name : ""));
        json_object_set_new(x, "max_isometric_force", json_real(m->max_isometric_force));
        json_object_set_new(x, "optimal_fiber_length", json_real(m->optimal_fiber_length));
        json_object_set_new(x, "tendon_slack_length", json_real(m->tendon_slack_length));
        json_object_set_new(x, "pennation_angle", json_real(m->pennation_angle));
        json_object_set_new(x, "max_contraction_velocity", json_real(m->max_contraction_velocity));
        json_object_set_new(x, "curves", json_string(curves_source(m)));
        json_object_set_new(x, "curve_sources", curves_json(m));
        for (int k = 0; k < m->n_params; ++k)
            json_object_set_new(params, m->params[k].name, json_real(m->params[k].value));
        json_object_set_new(x, "parameters", params);
        for (int k = 0; k < m->n_points; ++k)
            json_array_append_new(pts, point_json(d, &m->points[k]));
        json_object_set_new(x, "points", pts);
        for (int k = 0; k < m->n_wraps; ++k)
            json_array_append_new(wraps, wrap_json(d, &m->wraps[k]));
        json_object_set_new(x, "wraps", wraps);
        json_array_append_new(a, x);
    }
    return a;
}

static void point_text(FILE *out, const tlbf_model_desc *d, const tlbf_path_point_desc *p)
{
    fprintf(out, "        %-22s %-11s on %-16s", p->name ? p->name : "", point_type_name(p->type),
            body_name(d, p->body));
    if (p->type == TLBF_POINT_MOVING) {
        fprintf(out, " x, y, z = f(");
        for (int k = 0; k < 3; ++k)
            fprintf(out, "%s%s", k ? ", " : "",
                    p->moving_coordinate[k] >= 0 ? coord_name(d, p->moving_coordinate[k])
                                                 : "const");
        fprintf(out, ")\n");
        return;
    }
    fprintf(out, " (%9.5f, %9.5f, %9.5f) m", p->location[0], p->location[1], p->location[2]);
    if (p->type == TLBF_POINT_CONDITIONAL)
        fprintf(out, "  while %s in [%.4f, %.4f]", coord_name(d, p->coordinate), p->range[0],
                p->range[1]);
    fprintf(out, "\n");
}

static void wrap_text(FILE *out, const tlbf_model_desc *d, const tlbf_path_wrap_desc *pw)
{
    if (pw->wrap_object < 0 || pw->wrap_object >= d->n_wrap_objects) {
        fprintf(out, "        ? (missing wrap object)\n");
        return;
    }
    const tlbf_wrap_object_desc *w = &d->wrap_objects[pw->wrap_object];
    char size[160], range[64];
    wrap_size_text(w, size, sizeof size);
    if (pw->range[0] >= 0)
        snprintf(range, sizeof range, "points %d-%d", pw->range[0], pw->range[1]);
    else
        snprintf(range, sizeof range, "whole path");
    fprintf(out, "        %-22s %-9s on %-16s %s, quadrant %s, method %s, %s%s\n", w->name,
            wrap_type_name(w->type), body_name(d, w->body), size, w->quadrant,
            pw->method && pw->method[0] ? pw->method : "hybrid", range,
            w->active ? "" : " (inactive)");
}

void tlbf_cli_muscles_text(FILE *out, const tlbf_model_desc *d)
{
    for (int i = 0; i < d->n_muscles; ++i) {
        const tlbf_muscle_desc *m = &d->muscles[i];
        fprintf(out,
                "    %s (%s): F0 %.6g N, l_opt %.6g m, l_ts %.6g m, pennation %.6g rad, "
                "vmax %.6g l_opt/s, curves %s",
                m->name, m->class_name ? m->class_name : "?", m->max_isometric_force,
                m->optimal_fiber_length, m->tendon_slack_length, m->pennation_angle,
                m->max_contraction_velocity, curves_source(m));
        if (m->n_params) fprintf(out, ", %d more parameters (--json)", m->n_params);
        fprintf(out, "\n      path: %d points, %d wraps\n", m->n_points, m->n_wraps);
        for (int k = 0; k < m->n_points; ++k)
            point_text(out, d, &m->points[k]);
        for (int k = 0; k < m->n_wraps; ++k)
            wrap_text(out, d, &m->wraps[k]);
    }
}

void tlbf_cli_put_json(json_t *j, int real_precision)
{
    char *s = j ? json_dumps(j, JSON_INDENT(2) | JSON_REAL_PRECISION(real_precision)) : NULL;
    if (s) {
        puts(s);
        free(s);
    }
    json_decref(j);
}
