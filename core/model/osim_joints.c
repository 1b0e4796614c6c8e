/* osim_joints.c - the .osim reader's bodies (mass properties, wrap objects,
 * display meshes), joints with their coordinates, the topology check and
 * coordinate coupler constraints (docs/opensim-import.md). */
#define _POSIX_C_SOURCE 200809L /* strtok_r */
#include "osim_internal.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------ geometry, wraps */

static int add_mesh(osim_ctx *c, xmlNodePtr at, const char *file, const double scale[3], int body,
                    const tlbf_frame_desc *offset)
{
    const int i = tlbf_model_add_mesh(c->d, file, body, c->err);
    if (i < 0) return i;
    tlbf_mesh_desc *m = &c->d->meshes[i];
    memcpy(m->scale, scale, 3 * sizeof(double));
    m->offset = *offset;
    (void)at;
    return 0;
}

/* OpenSim 4: <attached_geometry> of a frame. */
static int read_attached_geometry(osim_ctx *c, xmlNodePtr frame_elem, int body)
{
    xmlNodePtr ag = osim_child(frame_elem, "attached_geometry");
    if (!ag) return 0;
    osim_use(ag);
    for (xmlNodePtr g = osim_first_elem(ag); g; g = osim_next_elem(g)) {
        if (!osim_tag_is(g, "Mesh"))
            continue; /* other display geometry: reported by the final walk */
        osim_use(g);
        char file[1024], sock[512];
        int found = 0, rc;
        double scale[3] = {1, 1, 1};
        if ((rc = osim_get_string(c, g, "mesh_file", file, sizeof file, &found))) return rc;
        if (!found || !file[0]) return osim_fail(c, g, TLBF_EINVAL, "Mesh has no <mesh_file>");
        if ((rc = osim_get_numbers(c, g, "scale_factors", scale, 3, NULL))) return rc;
        tlbf_frame_desc off;
        memset(&off, 0, sizeof off);
        int b = body;
        if ((rc = osim_get_string(c, g, "socket_frame", sock, sizeof sock, &found))) return rc;
        if (found && sock[0] && strcmp(sock, "..")) {
            if ((rc = osim_frame_of_path(c, g, g, sock, 0, &b, &off))) return rc;
        }
        if ((rc = add_mesh(c, g, file, scale, b, &off))) return rc;
    }
    return 0;
}

/* OpenSim <= 3: <VisibleObject> with geometry_files or a GeometrySet. */
static int read_visible_object(osim_ctx *c, xmlNodePtr body_elem, int body)
{
    xmlNodePtr vo = osim_child(body_elem, "VisibleObject");
    if (!vo) return 0;
    osim_use(vo);
    int rc;
    double vs[3] = {1, 1, 1}, vt[6] = {0, 0, 0, 0, 0, 0};
    if ((rc = osim_get_numbers(c, vo, "scale_factors", vs, 3, NULL)) ||
        (rc = osim_get_numbers(c, vo, "transform", vt, 6, NULL)))
        return rc;
    tlbf_frame_desc vf;
    memcpy(vf.rotation_xyz, vt, 3 * sizeof(double));
    memcpy(vf.translation, vt + 3, 3 * sizeof(double));
    xmlNodePtr gf = osim_prop(c, vo, "geometry_files");
    if (gf) {
        char *s = osim_text_of(gf);
        if (!s) return osim_oom(c);
        char *save = NULL;
        for (char *tok = strtok_r(s, " \t\r\n", &save); tok;
             tok = strtok_r(NULL, " \t\r\n", &save)) {
            if ((rc = add_mesh(c, gf, tok, vs, body, &vf))) {
                free(s);
                return rc;
            }
        }
        free(s);
    }
    xmlNodePtr gs = osim_child(vo, "GeometrySet");
    if (gs) {
        for (xmlNodePtr g = osim_first_elem(osim_objects_of(gs)); g; g = osim_next_elem(g)) {
            if (!osim_tag_is(g, "DisplayGeometry")) continue;
            osim_use(g);
            char file[1024];
            int found = 0;
            double gsf[3] = {1, 1, 1}, gt[6] = {0, 0, 0, 0, 0, 0};
            if ((rc = osim_get_string(c, g, "geometry_file", file, sizeof file, &found)) ||
                (rc = osim_get_numbers(c, g, "scale_factors", gsf, 3, NULL)) ||
                (rc = osim_get_numbers(c, g, "transform", gt, 6, NULL)))
                return rc;
            if (!file[0]) continue;
            tlbf_frame_desc gfd, off;
            memcpy(gfd.rotation_xyz, gt, 3 * sizeof(double));
            memcpy(gfd.translation, gt + 3, 3 * sizeof(double));
            osim_compose(&vf, &gfd, &off);
            double sc[3] = {vs[0] * gsf[0], vs[1] * gsf[1], vs[2] * gsf[2]};
            if ((rc = add_mesh(c, g, file, sc, body, &off))) return rc;
        }
    }
    return 0;
}

/* The wrap objects of frame_elem (a body, the ground or an offset frame
 * of a joint) on body `body`; in_body (NULL = the body's own frame) is
 * frame_elem's frame in the body, composed into each object's frame. */
static int read_wrap_objects(osim_ctx *c, xmlNodePtr frame_elem, int body,
                             const tlbf_frame_desc *in_body)
{
    xmlNodePtr objs = osim_objects_of(osim_child(frame_elem, "WrapObjectSet"));
    tlbf_model_desc *d = c->d;
    for (xmlNodePtr w = osim_first_elem(objs); w; w = osim_next_elem(w)) {
        const char *t = osim_tag(w);
        tlbf_wrap_type type;
        if (!strcmp(t, "WrapSphere"))
            type = TLBF_WRAP_SPHERE;
        else if (!strcmp(t, "WrapCylinder"))
            type = TLBF_WRAP_CYLINDER;
        else if (!strcmp(t, "WrapEllipsoid"))
            type = TLBF_WRAP_ELLIPSOID;
        else if (!strcmp(t, "WrapTorus"))
            type = TLBF_WRAP_TORUS;
        else
            return osim_fail(c, w, TLBF_EUNSUPPORTED,
                             "wrap object type <%s> is not supported (WrapSphere, WrapCylinder, "
                             "WrapEllipsoid, WrapTorus are)",
                             t);
        osim_use(w);
        char nm[256];
        osim_name_of(w, nm, sizeof nm);
        if (!nm[0]) return osim_fail(c, w, TLBF_EINVAL, "<%s> has no name", t);
        if (tlbf_model_find_wrap_object(d, nm) >= 0)
            return osim_fail(c, w, TLBF_EINVAL, "wrap object name '%s' is used twice", nm);
        const int wi = tlbf_model_add_wrap_object(d, nm, type, body, c->err);
        if (wi < 0) return wi;
        tlbf_wrap_object_desc *o = &d->wrap_objects[wi];
        o->loc.line = (int)xmlGetLineNo(w);
        int rc;
        if ((rc = osim_get_numbers(c, w, "xyz_body_rotation", o->frame.rotation_xyz, 3, NULL)) ||
            (rc = osim_get_numbers(c, w, "translation", o->frame.translation, 3, NULL)) ||
            (rc = osim_get_bool(c, w, "active", &o->active, NULL)))
            return rc;
        if (in_body) {
            const tlbf_frame_desc own = o->frame;
            osim_compose(in_body, &own, &o->frame);
        }
        char q[16];
        int found = 0;
        if ((rc = osim_get_string(c, w, "quadrant", q, sizeof q, &found))) return rc;
        if (!found || !q[0]) snprintf(q, sizeof q, "all");
        for (char *p = q; *p; ++p)
            *p = (char)tolower((unsigned char)*p);
        const char *qq = q[0] == '+' ? q + 1 : q;
        if (strcmp(qq, "all") && strcmp(qq, "x") && strcmp(qq, "y") && strcmp(qq, "z") &&
            strcmp(qq, "-x") && strcmp(qq, "-y") && strcmp(qq, "-z"))
            return osim_fail(c, w, TLBF_EINVAL,
                             "%s '%s': quadrant '%s' is not one of all, x, -x, y, -y, z, -z", t, nm,
                             q);
        memcpy(o->quadrant, qq, strlen(qq) + 1); /* at most "all" / "-x": fits */
        switch (type) {
        case TLBF_WRAP_SPHERE: rc = osim_get_required(c, w, "radius", &o->radius, 1); break;
        case TLBF_WRAP_CYLINDER:
            if (!(rc = osim_get_required(c, w, "radius", &o->radius, 1)))
                rc = osim_get_required(c, w, "length", &o->length, 1);
            break;
        case TLBF_WRAP_ELLIPSOID: rc = osim_get_required(c, w, "dimensions", o->radii, 3); break;
        case TLBF_WRAP_TORUS:
            if (!(rc = osim_get_required(c, w, "inner_radius", &o->inner_radius, 1)))
                rc = osim_get_required(c, w, "outer_radius", &o->outer_radius, 1);
            break;
        }
        if (rc) return rc;
        osim_use_tree(osim_child(w, "VisibleObject"));      /* display only */
        osim_use_tree(osim_child(w, "display_preference")); /* display only */
    }
    return 0;
}

/* OpenSim 4: the wrap objects of a joint's offset frames (any physical
 * frame may hold a WrapObjectSet), on the frame's body. */
static int offset_frame_wraps(osim_ctx *c, xmlNodePtr je)
{
    xmlNodePtr frames = osim_child(je, "frames");
    for (xmlNodePtr fe = osim_first_elem(frames); fe; fe = osim_next_elem(fe)) {
        if (!osim_child(fe, "WrapObjectSet")) continue;
        char nm[256];
        osim_name_of(fe, nm, sizeof nm);
        int body, rc;
        tlbf_frame_desc f;
        if ((rc = osim_frame_of_path(c, je, fe, nm, 0, &body, &f)) ||
            (rc = read_wrap_objects(c, fe, body, &f)))
            return rc;
    }
    return 0;
}

/* -------------------------------------------------------------- bodies */

/* Some published models (MoBL 2016's clavicle and scapula) give products of
 * inertia in the opposite sign convention (+integral of xy dm, as SIMM
 * wrote them): as printed the tensor is not physical, negated it is.
 * OpenSim builds them unchecked. tlbf flips the sign and says so in a note
 * naming the body and line (--strict makes that an error); a tensor that
 * no sign makes physical is left for validation to refuse. */
static int repair_inertia_sign(osim_ctx *c, xmlNodePtr at, const char *name, double I[6])
{
    double lam[3], flipped[6] = {I[0], I[1], I[2], -I[3], -I[4], -I[5]}, lam_f[3];
    if (tlbf_inertia_check(I, lam) <= 0 || tlbf_inertia_check(flipped, lam_f) != 0) return 0;
    memcpy(I, flipped, sizeof flipped);
    char key[300];
    snprintf(key, sizeof key, "inertia-sign/%s", name);
    return osim_add_note(
        c, key, at,
        "body '%s': inertia as written is not physical (principal moments %g %g %g "
        "violate the triangle inequality); its products of inertia were negated "
        "(the opposite sign convention), which makes it physical (principal "
        "moments %g %g %g)",
        name, lam[0], lam[1], lam[2], lam_f[0], lam_f[1], lam_f[2]);
}

int osim_add_body(osim_ctx *c, xmlNodePtr e, const char *name, int v4)
{
    tlbf_model_desc *d = c->d;
    if (tlbf_model_find_body(d, name) >= 0)
        return osim_fail(c, e, TLBF_EINVAL, "body name '%s' is used twice", name);
    if (tlbf_array_reserve((void **)&c->body_elem, &c->cap_body_elem, d->n_bodies + 1,
                           sizeof *c->body_elem) ||
        tlbf_array_reserve((void **)&c->v3_joint, &c->cap_v3_joint, d->n_bodies + 1,
                           sizeof *c->v3_joint))
        return osim_oom(c);
    const int idx = tlbf_model_add_body(d, name, c->err);
    if (idx < 0) return idx;
    tlbf_body_desc *b = &d->bodies[idx];
    c->body_elem[idx] = e;
    c->v3_joint[idx] = NULL;
    b->loc.line = (int)xmlGetLineNo(e);
    int rc;
    if ((rc = osim_get_numbers(c, e, "mass", &b->mass, 1, NULL)) ||
        (rc = osim_get_numbers(c, e, "mass_center", b->mass_center, 3, NULL)))
        return rc;
    xmlNodePtr in = osim_prop(c, e, "inertia");
    if (in) {
        double v[16];
        int n = 0;
        if ((rc = osim_get_numbers_at(c, e, in, v, 16, &n))) return rc;
        if (n == 3) {
            v[3] = v[4] = v[5] = 0.0;
        } else if (n != 6) {
            return osim_fail(c, in, TLBF_EPARSE,
                             "body '%s': <inertia> needs 6 numbers (Ixx Iyy Izz Ixy Ixz Iyz)",
                             name);
        }
        memcpy(b->inertia, v, sizeof b->inertia);
    } else {
        static const char *const keys[6] = {"inertia_xx", "inertia_yy", "inertia_zz",
                                            "inertia_xy", "inertia_xz", "inertia_yz"};
        for (int i = 0; i < 6; ++i)
            if ((rc = osim_get_numbers(c, e, keys[i], &b->inertia[i], 1, NULL))) return rc;
    }
    if (!isfinite(b->mass))
        return osim_fail(c, e, TLBF_ENUMERIC, "body '%s': mass is not finite", name);
    if ((rc = repair_inertia_sign(c, in ? in : e, name, b->inertia))) return rc;
    if ((rc = read_wrap_objects(c, e, idx, NULL))) return rc;
    if (v4) {
        if ((rc = read_attached_geometry(c, e, idx))) return rc;
    } else {
        if ((rc = read_visible_object(c, e, idx))) return rc;
        xmlNodePtr j = osim_child(e, "Joint");
        if (j) {
            osim_use(j);
            c->v3_joint[idx] = osim_first_elem(j);
            if (osim_next_elem(c->v3_joint[idx]))
                return osim_fail(c, osim_next_elem(c->v3_joint[idx]), TLBF_EINVAL,
                                 "body '%s' holds more than one joint", name);
        }
    }
    osim_use_tree(osim_child(e, "FrameGeometry"));
    return 0;
}

int osim_read_ground(osim_ctx *c, xmlNodePtr g, int v4)
{
    /* body 0 exists already (tlbf_model_desc_init); ground's mass
     * properties in OpenSim 3 files (often 1 1 1) are meaningless: skipped */
    c->body_elem[0] = g;
    osim_use(g);
    if (!g) return 0;
    static const char *const skip[] = {"mass",       "mass_center",  "inertia",    "inertia_xx",
                                       "inertia_yy", "inertia_zz",   "inertia_xy", "inertia_xz",
                                       "inertia_yz", "FrameGeometry"};
    for (size_t i = 0; i < sizeof skip / sizeof skip[0]; ++i)
        osim_use_tree(osim_child(g, skip[i]));
    xmlNodePtr j = osim_child(g, "Joint");
    if (j) {
        if (osim_first_elem(j)) return osim_fail(c, j, TLBF_EINVAL, "the ground body has a joint");
        osim_use(j);
    }
    int rc;
    if ((rc = read_wrap_objects(c, g, 0, NULL))) return rc;
    return v4 ? read_attached_geometry(c, g, 0) : read_visible_object(c, g, 0);
}

/* -------------------------------------------------------------- joints */

/* A default outside the range is an error, except a miss by rounding (at
 * most 1e-6 of the range's width, at least 1e-6 absolute), as MoBL 2016's
 * elbow_flexion (-2e-8 in [0, 2.27]) has: that one is clamped, with a note
 * (docs/opensim-import.md). */
static int check_default_in_range(osim_ctx *c, xmlNodePtr ce, tlbf_coordinate_desc *q)
{
    const double v = q->default_value, lo = q->range[0], hi = q->range[1];
    if (v >= lo && v <= hi) return 0;
    xmlNodePtr at = osim_child(ce, "default_value") ? osim_child(ce, "default_value") : ce;
    char vs[32], los[32], his[32];
    tlbf_format_double(v, vs, sizeof vs);
    tlbf_format_double(lo, los, sizeof los);
    tlbf_format_double(hi, his, sizeof his);
    const double tol = 1e-6 * fmax(1.0, hi - lo);
    if (v < lo - tol || v > hi + tol)
        return osim_fail(c, at, TLBF_EINVAL,
                         "coordinate '%s': default_value %s is outside its range [%s, %s]", q->name,
                         vs, los, his);
    q->default_value = v < lo ? lo : hi;
    char key[300];
    snprintf(key, sizeof key, "default-outside-range/%.200s", q->name);
    return osim_add_note(c, key, at,
                         "coordinate '%s': default_value %s is outside its range [%s, %s] by "
                         "rounding; clamped to %s",
                         q->name, vs, los, his, v < lo ? los : his);
}

static int add_coordinate(osim_ctx *c, xmlNodePtr ce, int joint, int *index, int *motion_given)
{
    tlbf_model_desc *d = c->d;
    char nm[256];
    osim_name_of(ce, nm, sizeof nm);
    if (!nm[0]) return osim_fail(c, ce, TLBF_EINVAL, "Coordinate has no name");
    if (tlbf_model_find_coordinate(d, nm) >= 0)
        return osim_fail(c, ce, TLBF_EINVAL, "coordinate name '%s' is used twice", nm);
    /* rotational until the joint or motion_type decides; the builder also
     * lists the coordinate among the joint's */
    const int qi = tlbf_model_add_coordinate(d, nm, joint, TLBF_MOTION_ROTATIONAL, c->err);
    if (qi < 0) return qi;
    tlbf_coordinate_desc *q = &d->coords[qi];
    *index = qi;
    osim_use(ce);
    q->loc.line = (int)xmlGetLineNo(ce);
    q->range[0] = -10.0; /* OpenSim's default range, not the description's */
    q->range[1] = 10.0;
    *motion_given = 0;
    int rc, prescribed = 0, found = 0;
    if ((rc = osim_get_numbers(c, ce, "default_value", &q->default_value, 1, NULL)) ||
        (rc = osim_get_numbers(c, ce, "default_speed_value", &q->default_speed, 1, NULL)) ||
        (rc = osim_get_numbers(c, ce, "range", q->range, 2, NULL)) ||
        (rc = osim_get_bool(c, ce, "locked", &q->locked, NULL)) ||
        (rc = osim_get_bool(c, ce, "clamped", &q->clamped, NULL)) ||
        (rc = osim_get_bool(c, ce, "prescribed", &prescribed, NULL)))
        return rc;
    if (!(q->range[0] <= q->range[1]))
        return osim_fail(c, osim_child(ce, "range"), TLBF_EINVAL,
                         "coordinate '%s': range %g %g has its minimum above its maximum", nm,
                         q->range[0], q->range[1]);
    if ((rc = check_default_in_range(c, ce, q))) return rc;
    if (prescribed)
        return osim_fail(c, ce, TLBF_EUNSUPPORTED,
                         "coordinate '%s' is prescribed: prescribed motion is not supported", nm);
    xmlNodePtr pf = osim_child(ce, "prescribed_function");
    if (pf) {
        osim_use_tree(pf);
        if (osim_first_elem(pf) && !prescribed &&
            (rc = osim_add_note(c, "Coordinate/prescribed_function", pf,
                                "<prescribed_function> of coordinate '%s' ignored (prescribed "
                                "is false)",
                                nm)))
            return rc;
    }
    char mt[64];
    if ((rc = osim_get_string(c, ce, "motion_type", mt, sizeof mt, &found))) return rc;
    if (found) {
        for (char *p = mt; *p; ++p)
            *p = (char)tolower((unsigned char)*p);
        if (!strcmp(mt, "rotational"))
            q->motion = TLBF_MOTION_ROTATIONAL;
        else if (!strcmp(mt, "translational"))
            q->motion = TLBF_MOTION_TRANSLATIONAL;
        else if (!strcmp(mt, "coupled"))
            q->motion = TLBF_MOTION_COUPLED;
        else
            return osim_fail(c, ce, TLBF_EINVAL, "coordinate '%s': unknown motion_type '%s'", nm,
                             mt);
        *motion_given = 1;
    }
    /* assembly hints and GUI keys: no effect on the model's dynamics */
    osim_use_tree(osim_child(ce, "initial_value"));
    osim_use_tree(osim_child(ce, "keys"));
    osim_use_tree(osim_child(ce, "is_free_to_satisfy_constraints"));
    return 0;
}

static int split_names(osim_ctx *c, xmlNodePtr e, char names[6][256], int *n)
{
    char *s = osim_text_of(e);
    if (!s) return osim_oom(c);
    *n = 0;
    char *save = NULL;
    for (char *tok = strtok_r(s, " \t\r\n", &save); tok; tok = strtok_r(NULL, " \t\r\n", &save)) {
        if (*n >= 6) {
            free(s);
            return osim_fail(c, e, TLBF_EINVAL, "<%s>: more than 6 coordinates", osim_tag(e));
        }
        snprintf(names[*n], 256, "%s", tok);
        (*n)++;
    }
    free(s);
    return 0;
}

static const char *const axis_names[6] = {"rotation1",    "rotation2",    "rotation3",
                                          "translation1", "translation2", "translation3"};

static int read_spatial_transform(osim_ctx *c, xmlNodePtr je, tlbf_joint_desc *j, int first_coord)
{
    char jn[256];
    snprintf(jn, sizeof jn, "%s", j->name);
    xmlNodePtr st = osim_child(je, "SpatialTransform");
    if (!st) {
        if (osim_child(je, "TransformAxisSet"))
            return osim_fail(c, osim_child(je, "TransformAxisSet"), TLBF_EUNSUPPORTED,
                             "CustomJoint '%s': <TransformAxisSet> (OpenSim before 1.9.1) is not "
                             "supported; open and save the model in OpenSim to update it",
                             jn);
        return osim_fail(c, je, TLBF_EINVAL, "CustomJoint '%s' has no <SpatialTransform>", jn);
    }
    osim_use(st);
    xmlNodePtr axes_e[6] = {0};
    for (xmlNodePtr a = osim_first_elem(st); a; a = osim_next_elem(a)) {
        if (!osim_tag_is(a, "TransformAxis")) continue; /* reported by the final walk */
        char an[64];
        osim_name_of(a, an, sizeof an);
        int k = -1;
        for (int i = 0; i < 6; ++i)
            if (!strcmp(an, axis_names[i])) k = i;
        if (k < 0)
            return osim_fail(c, a, TLBF_EINVAL,
                             "CustomJoint '%s': TransformAxis '%s' is not one of rotation1..3, "
                             "translation1..3",
                             jn, an);
        if (axes_e[k])
            return osim_fail(c, a, TLBF_EINVAL, "CustomJoint '%s': TransformAxis '%s' given twice",
                             jn, an);
        axes_e[k] = a;
    }
    static const double default_axes[6][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1},
                                              {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    int used[6] = {0};
    for (int k = 0; k < 6; ++k) {
        tlbf_axis_desc *ax = &j->axes[k];
        memcpy(ax->axis, default_axes[k], sizeof ax->axis);
        xmlNodePtr a = axes_e[k];
        int rc;
        if (!a) {
            if ((rc = tlbf_function_make_constant(&ax->function, 0.0, c->err))) return rc;
            continue;
        }
        osim_use(a);
        if ((rc = osim_get_numbers(c, a, "axis", ax->axis, 3, NULL))) return rc;
        double nrm =
            sqrt(ax->axis[0] * ax->axis[0] + ax->axis[1] * ax->axis[1] + ax->axis[2] * ax->axis[2]);
        if (!(nrm > 0.0))
            return osim_fail(c, a, TLBF_EINVAL, "CustomJoint '%s': %s has a zero axis", jn,
                             axis_names[k]);
        char names[6][256];
        int n = 0;
        xmlNodePtr ce = osim_prop(c, a, "coordinates");
        if (!ce) ce = osim_prop(c, a, "coordinate");
        if (ce && (rc = split_names(c, ce, names, &n))) return rc;
        for (int i = 0; i < n; ++i) {
            int q = tlbf_model_find_coordinate(c->d, names[i]);
            int m = -1;
            for (int t = 0; t < j->n_coords; ++t)
                if (j->coords[t] == q) m = t;
            if (q < first_coord || m < 0)
                return osim_fail(c, ce, TLBF_EINVAL,
                                 "CustomJoint '%s': %s uses coordinate '%s', which is not one of "
                                 "the joint's coordinates",
                                 jn, axis_names[k], names[i]);
            ax->coords[i] = q;
            used[m] = 1;
        }
        ax->n_coords = n;
        int found = 0;
        if ((rc = osim_get_function(c, a, "function", n, &ax->function, &found))) return rc;
        if (!found) {
            /* OpenSim (SpatialTransform::connectToJoint): identity for one
             * coordinate, the constant 0 for none */
            if (n == 0)
                rc = tlbf_function_make_constant(&ax->function, 0.0, c->err);
            else if (n == 1) {
                const double one = 1.0;
                rc = tlbf_function_make_linear(&ax->function, 1, &one, 0.0, c->err);
            } else
                rc = osim_fail(c, a, TLBF_EINVAL,
                               "CustomJoint '%s': %s has %d coordinates but no function", jn,
                               axis_names[k], n);
            if (rc) return rc;
        }
    }
    for (int t = 0; t < j->n_coords; ++t)
        if (!used[t])
            return osim_fail(c, je, TLBF_EINVAL,
                             "CustomJoint '%s': coordinate '%s' drives none of the TransformAxes",
                             jn, c->d->coords[j->coords[t]].name);
    /* Motion types where the file gives none (OpenSim <= 3 files, most 4.x
     * files): a coordinate that drives exactly one axis, as that axis'
     * displacement (linear, slope 1, intercept 0), is rotational or
     * translational by the axis; any other use is coupled. (OpenSim's own
     * CustomJoint::constructCoordinates looks at the rotation axes only and
     * tests the coordinate's index instead of the axis'; this is the rule it
     * means.) */
    for (int t = 0; t < j->n_coords; ++t) {
        tlbf_coordinate_desc *q = &c->d->coords[j->coords[t]];
        if (c->motion_given[t]) continue;
        int uses = 0, identity_axis = -1;
        for (int k = 0; k < 6; ++k) {
            const tlbf_axis_desc *ax = &j->axes[k];
            for (int i = 0; i < ax->n_coords; ++i) {
                if (ax->coords[i] != j->coords[t]) continue;
                ++uses;
                if (ax->n_coords == 1 && ax->function.type == TLBF_FN_LINEAR &&
                    ax->function.n == 2 && ax->function.c[0] == 1.0 && ax->function.c[1] == 0.0 &&
                    ax->function.scale == 1.0)
                    identity_axis = k;
            }
        }
        if (uses == 1 && identity_axis >= 0)
            q->motion = identity_axis < 3 ? TLBF_MOTION_ROTATIONAL : TLBF_MOTION_TRANSLATIONAL;
        else
            q->motion = TLBF_MOTION_COUPLED;
    }
    return 0;
}

typedef struct joint_type_info {
    const char *tag;
    tlbf_joint_type type;
    int n_coords;
} joint_type_info;

/* SliderJoint and PlanarJoint have no type of their own in tlbf: they are
 * written as the custom joints they are (translation along the joint
 * frame's x; rotation about z then translations along x and y, all in the
 * parent's joint frame, as Simbody's Slider and Planar mobilizers). */
static const joint_type_info joint_types[] = {
    {"WeldJoint", TLBF_JOINT_WELD, 0},           {"PinJoint", TLBF_JOINT_PIN, 1},
    {"UniversalJoint", TLBF_JOINT_UNIVERSAL, 2}, {"GimbalJoint", TLBF_JOINT_GIMBAL, 3},
    {"BallJoint", TLBF_JOINT_BALL, 3},           {"FreeJoint", TLBF_JOINT_FREE, 6},
    {"CustomJoint", TLBF_JOINT_CUSTOM, -1},      {"SliderJoint", TLBF_JOINT_CUSTOM, 1},
    {"PlanarJoint", TLBF_JOINT_CUSTOM, 3},
};

/* The custom-joint axes of a SliderJoint (1 coordinate) or PlanarJoint (3). */
static int synthesize_axes(osim_ctx *c, tlbf_joint_desc *j)
{
    /* axis slots: rotation about z, x, y (independent directions), then
     * translations along x, y, z */
    static const double dirs[6][3] = {{0, 0, 1}, {1, 0, 0}, {0, 1, 0},
                                      {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    /* which coordinate drives each slot (-1: constant 0) */
    const int planar[6] = {0, -1, -1, 1, 2, -1}, slider[6] = {-1, -1, -1, 0, -1, -1};
    const int *use_q = j->n_coords == 3 ? planar : slider;
    for (int k = 0; k < 6; ++k) {
        tlbf_axis_desc *ax = &j->axes[k];
        memcpy(ax->axis, dirs[k], sizeof ax->axis);
        int rc;
        if (use_q[k] < 0) {
            rc = tlbf_function_make_constant(&ax->function, 0.0, c->err);
        } else {
            const double one = 1.0;
            ax->n_coords = 1;
            ax->coords[0] = j->coords[use_q[k]];
            rc = tlbf_function_make_linear(&ax->function, 1, &one, 0.0, c->err);
        }
        if (rc) return rc;
    }
    for (int t = 0; t < j->n_coords; ++t) {
        if (!c->motion_given[t])
            c->d->coords[j->coords[t]].motion =
                (j->n_coords == 3 && t == 0) ? TLBF_MOTION_ROTATIONAL : TLBF_MOTION_TRANSLATIONAL;
    }
    return 0;
}

/* One joint: je is the joint element; for OpenSim <= 3 child_body is the body
 * that holds it, for OpenSim 4 -1. */
int osim_read_joint(osim_ctx *c, xmlNodePtr je, int child_body)
{
    tlbf_model_desc *d = c->d;
    const joint_type_info *ti = NULL;
    for (size_t i = 0; i < sizeof joint_types / sizeof joint_types[0]; ++i)
        if (!strcmp(osim_tag(je), joint_types[i].tag)) ti = &joint_types[i];
    char jn[256];
    osim_name_of(je, jn, sizeof jn);
    if (!ti)
        return osim_fail(c, je, TLBF_EUNSUPPORTED,
                         "joint '%s': joint type <%s> is not supported (WeldJoint, PinJoint, "
                         "SliderJoint, PlanarJoint, UniversalJoint, GimbalJoint, BallJoint, "
                         "FreeJoint, CustomJoint are)",
                         jn, osim_tag(je));
    osim_use(je);
    if (!jn[0]) return osim_fail(c, je, TLBF_EINVAL, "<%s> has no name", osim_tag(je));
    for (int i = 0; i < d->n_joints; ++i)
        if (!strcmp(d->joints[i].name, jn))
            return osim_fail(c, je, TLBF_EINVAL, "joint name '%s' is used twice", jn);
    int rev = 0, rc;
    if ((rc = osim_get_bool(c, je, "reverse", &rev, NULL))) return rc;
    if (rev)
        return osim_fail(c, je, TLBF_EUNSUPPORTED, "joint '%s': reversed joints are not supported",
                         jn);
    /* parent and child are resolved below */
    const int ji = tlbf_model_add_joint(d, jn, ti->type, -1, -1, c->err);
    if (ji < 0) return ji;
    tlbf_joint_desc *j = &d->joints[ji];
    j->loc.line = (int)xmlGetLineNo(je);

    if (child_body < 0) { /* OpenSim 4: sockets */
        char pp[512], cp[512];
        int fp = 0, fc = 0;
        if ((rc = osim_get_string(c, je, "socket_parent_frame", pp, sizeof pp, &fp)) ||
            (rc = osim_get_string(c, je, "socket_child_frame", cp, sizeof cp, &fc)))
            return rc;
        if (!fp || !fc)
            return osim_fail(c, je, TLBF_EINVAL,
                             "joint '%s' needs socket_parent_frame and socket_child_frame", jn);
        osim_use(osim_child(je, "frames"));
        if ((rc = osim_frame_of_path(c, je, osim_child(je, "socket_parent_frame"), pp, 0,
                                     &j->parent, &j->in_parent)) ||
            (rc = osim_frame_of_path(c, je, osim_child(je, "socket_child_frame"), cp, 0, &j->child,
                                     &j->in_child)) ||
            (rc = offset_frame_wraps(c, je)))
            return rc;
    } else { /* OpenSim <= 3: inside the child body */
        char pb[256];
        int found = 0;
        if ((rc = osim_get_string(c, je, "parent_body", pb, sizeof pb, &found))) return rc;
        if (!found || !pb[0])
            return osim_fail(c, je, TLBF_EINVAL, "joint '%s' has no <parent_body>", jn);
        j->parent = tlbf_model_find_body(d, pb);
        if (j->parent < 0)
            return osim_fail(c, osim_child(je, "parent_body"), TLBF_EINVAL,
                             "joint '%s': parent body '%s' not found", jn, pb);
        j->child = child_body;
        if ((rc = osim_get_numbers(c, je, "location_in_parent", j->in_parent.translation, 3,
                                   NULL)) ||
            (rc = osim_get_numbers(c, je, "orientation_in_parent", j->in_parent.rotation_xyz, 3,
                                   NULL)) ||
            (rc = osim_get_numbers(c, je, "location", j->in_child.translation, 3, NULL)) ||
            (rc = osim_get_numbers(c, je, "orientation", j->in_child.rotation_xyz, 3, NULL)))
            return rc;
    }
    if (j->child == 0)
        return osim_fail(c, je, TLBF_EINVAL, "joint '%s': the ground cannot be a joint's child",
                         jn);
    if (j->parent == j->child)
        return osim_fail(c, je, TLBF_EINVAL, "joint '%s' connects body '%s' to itself", jn,
                         d->bodies[j->child].name);
    for (int i = 0; i < ji; ++i)
        if (d->joints[i].child == j->child)
            return osim_fail(c, je, TLBF_EINVAL,
                             "joint '%s': body '%s' is already the child of joint '%s'", jn,
                             d->bodies[j->child].name, d->joints[i].name);

    /* coordinates, in the joint's order (its mobility order) */
    xmlNodePtr cs = osim_child(je, "CoordinateSet");
    xmlNodePtr list = cs ? osim_objects_of(cs) : osim_child(je, "coordinates");
    osim_use(list);
    int first = d->n_coords;
    for (xmlNodePtr ce = osim_first_elem(list); ce; ce = osim_next_elem(ce)) {
        if (!osim_tag_is(ce, "Coordinate")) continue;
        if (j->n_coords >= 6)
            return osim_fail(c, ce, TLBF_EINVAL, "joint '%s' has more than 6 coordinates", jn);
        int qi = -1;
        if ((rc = add_coordinate(c, ce, ji, &qi, &c->motion_given[j->n_coords]))) return rc;
        /* d->joints does not move here (the builder grows coords only) and
         * lists qi among j->coords */
        (void)qi;
    }
    if (ti->n_coords >= 0 && j->n_coords != ti->n_coords)
        return osim_fail(c, je, TLBF_EINVAL, "%s '%s' has %d coordinates; it needs %d",
                         osim_tag(je), jn, j->n_coords, ti->n_coords);
    if (ti->type == TLBF_JOINT_CUSTOM && ti->n_coords > 0) {
        if ((rc = synthesize_axes(c, j))) return rc;
    } else if (ti->type == TLBF_JOINT_CUSTOM) {
        if (j->n_coords == 0)
            return osim_fail(c, je, TLBF_EINVAL, "CustomJoint '%s' has no coordinates", jn);
        if ((rc = read_spatial_transform(c, je, j, first))) return rc;
    } else {
        for (int t = 0; t < j->n_coords; ++t) {
            tlbf_coordinate_desc *q = &d->coords[j->coords[t]];
            if (!c->motion_given[t])
                q->motion = (ti->type == TLBF_JOINT_FREE && t >= 3) ? TLBF_MOTION_TRANSLATIONAL
                                                                    : TLBF_MOTION_ROTATIONAL;
        }
    }
    return 0;
}

int osim_check_topology(osim_ctx *c)
{
    tlbf_model_desc *d = c->d;
    int *parent_joint = malloc((size_t)d->n_bodies * sizeof *parent_joint);
    if (!parent_joint) return osim_oom(c);
    for (int b = 0; b < d->n_bodies; ++b)
        parent_joint[b] = -1;
    for (int i = 0; i < d->n_joints; ++i)
        parent_joint[d->joints[i].child] = i;
    int rc = 0;
    for (int b = 1; b < d->n_bodies && !rc; ++b) {
        if (parent_joint[b] < 0) {
            rc = osim_fail(c, c->body_elem[b], TLBF_EINVAL,
                           "body '%s' has no joint (every body but the ground needs one)",
                           d->bodies[b].name);
            break;
        }
        int cur = b, steps = 0;
        while (cur != 0 && steps <= d->n_bodies) {
            cur = d->joints[parent_joint[cur]].parent;
            ++steps;
            if (cur != 0 && parent_joint[cur] < 0) break;
        }
        if (cur != 0) {
            const tlbf_joint_desc *j = &d->joints[parent_joint[b]];
            rc = tlbf_error_set(c->err, TLBF_EINVAL,
                                "%s:%d: joint '%s': body '%s' is not connected to the ground "
                                "(the joints form a cycle)",
                                c->src, j->loc.line, j->name, d->bodies[b].name);
        }
    }
    free(parent_joint);
    return rc;
}

/* --------------------------------------------------------- constraints */

int osim_read_constraints(osim_ctx *c)
{
    xmlNodePtr objs = osim_objects_of(osim_child(c->model, "ConstraintSet"));
    tlbf_model_desc *d = c->d;
    for (xmlNodePtr e = osim_first_elem(objs); e; e = osim_next_elem(e)) {
        char nm[256];
        osim_name_of(e, nm, sizeof nm);
        int disabled = 0, enforced = 1, rc;
        if ((rc = osim_get_bool(c, e, "isDisabled", &disabled, NULL)) ||
            (rc = osim_get_bool(c, e, "isEnforced", &enforced, NULL)))
            return rc;
        int active = !disabled && enforced;
        if (!osim_tag_is(e, "CoordinateCouplerConstraint")) {
            if (active)
                return osim_fail(c, e, TLBF_EUNSUPPORTED,
                                 "constraint '%s': <%s> is not supported (only "
                                 "CoordinateCouplerConstraint is)",
                                 nm, osim_tag(e));
            osim_use_tree(e);
            if ((rc = osim_add_note(c, osim_tag(e), e, "disabled <%s> '%s' ignored", osim_tag(e),
                                    nm)))
                return rc;
            continue;
        }
        osim_use(e);
        char dep[256];
        int found = 0;
        if ((rc = osim_get_string(c, e, "dependent_coordinate_name", dep, sizeof dep, &found)))
            return rc;
        if (!found || !dep[0])
            return osim_fail(c, e, TLBF_EINVAL, "constraint '%s' has no dependent_coordinate_name",
                             nm);
        int qd = tlbf_model_find_coordinate(d, dep);
        if (qd < 0)
            return osim_fail(c, osim_child(e, "dependent_coordinate_name"), TLBF_EINVAL,
                             "constraint '%s': dependent coordinate '%s' not found", nm, dep);
        xmlNodePtr ie = osim_prop(c, e, "independent_coordinate_names");
        if (!ie)
            return osim_fail(c, e, TLBF_EINVAL,
                             "constraint '%s' has no independent_coordinate_names", nm);
        char names[6][256];
        int n = 0;
        if ((rc = split_names(c, ie, names, &n))) return rc;
        if (n == 0)
            return osim_fail(c, ie, TLBF_EINVAL, "constraint '%s': no independent coordinates", nm);
        const int ki = tlbf_model_add_coupling(d, nm[0] ? nm : dep, c->err);
        if (ki < 0) return ki;
        tlbf_coupling_desc *k = &d->couplings[ki];
        k->dependent = qd;
        k->active = active;
        k->loc.line = (int)xmlGetLineNo(e);
        k->n_independent = n;
        for (int i = 0; i < n; ++i) {
            k->independent[i] = tlbf_model_find_coordinate(d, names[i]);
            if (k->independent[i] < 0)
                return osim_fail(c, ie, TLBF_EINVAL,
                                 "constraint '%s': independent coordinate '%s' not found", nm,
                                 names[i]);
            if (k->independent[i] == qd)
                return osim_fail(c, ie, TLBF_EINVAL,
                                 "constraint '%s': coordinate '%s' depends on itself", nm, dep);
        }
        if ((rc = osim_get_function(c, e, "coupled_coordinates_function", n, &k->function, &found)))
            return rc;
        if (!found)
            return osim_fail(c, e, TLBF_EINVAL,
                             "constraint '%s' has no coupled_coordinates_function", nm);
        double s = 1.0;
        if ((rc = osim_get_numbers(c, e, "scale_factor", &s, 1, NULL))) return rc;
        k->function.scale *= s;
    }
    return 0;
}
