/* muscle_set.c - the model's muscles compiled against a system: the
 * musculotendon models (muscles/tlbf_muscle.h), each path's layout for the
 * engines, the wrap surfaces and every workspace of an evaluation, sized here
 * once (docs/paths.md, "Moment arms, the constraint manifold and
 * continuity"). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "system_internal.h"

/* Polyline points per path: the listed points, plus for each wrap its two
 * tangent points and the samples of the arc an engine draws. */
#define MSYS_POLYLINE_PER_WRAP 66

const char *tlbf_path_engine_name(tlbf_path_engine e)
{
    switch (e) {
    case TLBF_PATHS_ANALYTIC: return "analytic";
    case TLBF_PATHS_SIMBODY: return "simbody";
    }
    return NULL;
}

int tlbf_path_engine_from_name(const char *name)
{
    if (!name) return -1;
    if (!strcmp(name, "analytic")) return TLBF_PATHS_ANALYTIC;
    if (!strcmp(name, "simbody")) return TLBF_PATHS_SIMBODY;
    return -1;
}

/* "file:line: " or "file: " before a message about a model element. */
static int element_error(const tlbf_model_desc *d, tlbf_source_loc loc, int code, tlbf_error *err,
                         const char *msg)
{
    const char *src = tlbf_sys_source_name(d);
    if (loc.line > 0) return tlbf_error_set(err, code, "%.400s:%d: %.600s", src, loc.line, msg);
    return tlbf_error_set(err, code, "%.400s: %.600s", src, msg);
}

/* file:line before a message an engine helper wrote about an element. */
static int element_prefix(const tlbf_model_desc *d, tlbf_source_loc loc, tlbf_error *err)
{
    const char *src = tlbf_sys_source_name(d);
    if (loc.line > 0) return tlbf_error_prefix(err, "%.400s:%d: ", src, loc.line);
    return tlbf_error_prefix(err, "%.400s: ", src);
}

/* Bodies of the points and wrap objects exist; enough points. */
static int check_path(const tlbf_model_desc *d, const tlbf_muscle_desc *m, tlbf_error *err)
{
    char msg[512];
    if (m->n_points < 2) {
        snprintf(msg, sizeof msg, "muscle '%s': its path has %d point(s), at least 2 are needed",
                 m->name, m->n_points);
        return element_error(d, m->loc, TLBF_EINVAL, err, msg);
    }
    for (int k = 0; k < m->n_points; ++k) {
        const tlbf_path_point_desc *pt = &m->points[k];
        if (pt->body < 0 || pt->body >= d->n_bodies) {
            snprintf(msg, sizeof msg,
                     "muscle '%s': path point '%s' is on a missing body (index %d)", m->name,
                     pt->name ? pt->name : "?", pt->body);
            return element_error(d, pt->loc.line > 0 ? pt->loc : m->loc, TLBF_EINVAL, err, msg);
        }
        int c = pt->type == TLBF_POINT_CONDITIONAL ? pt->coordinate : -1;
        if (pt->type == TLBF_POINT_CONDITIONAL && (c < 0 || c >= d->n_coords)) {
            snprintf(msg, sizeof msg, "muscle '%s': conditional path point '%s' has no coordinate",
                     m->name, pt->name ? pt->name : "?");
            return element_error(d, pt->loc.line > 0 ? pt->loc : m->loc, TLBF_EINVAL, err, msg);
        }
    }
    for (int k = 0; k < m->n_wraps; ++k) {
        int w = m->wraps[k].wrap_object;
        if (w < 0 || w >= d->n_wrap_objects) {
            snprintf(msg, sizeof msg, "muscle '%s': wrap %d names a missing wrap object (index %d)",
                     m->name, k + 1, w);
            return element_error(d, m->loc, TLBF_EINVAL, err, msg);
        }
        int b = d->wrap_objects[w].body;
        if (b < 0 || b >= d->n_bodies) {
            snprintf(msg, sizeof msg, "wrap object '%s' is on a missing body (index %d)",
                     d->wrap_objects[w].name, b);
            return element_error(d, d->wrap_objects[w].loc, TLBF_EINVAL, err, msg);
        }
    }
    return 0;
}

static int build_muscle(const tlbf_model_desc *d, const tlbf_muscle_desc *m, tlbf_muscle **out,
                        tlbf_error *err)
{
    const char **names = calloc((size_t)m->n_params + 1, sizeof *names);
    double *values = calloc((size_t)m->n_params + 1, sizeof *values);
    if (!names || !values) {
        free(names);
        free(values);
        return tlbf_error_set(err, TLBF_ENOMEM, "muscle '%s': out of memory", m->name);
    }
    for (int k = 0; k < m->n_params; ++k) {
        names[k] = m->params[k].name;
        values[k] = m->params[k].value;
    }
    tlbf_muscle_input in = {
        .name = m->name,
        .class_name = m->class_name,
        .source_file = tlbf_sys_source_name(d),
        .source_line = m->loc.line,
        .max_isometric_force = m->max_isometric_force,
        .optimal_fiber_length = m->optimal_fiber_length,
        .tendon_slack_length = m->tendon_slack_length,
        .pennation_angle = m->pennation_angle,
        .max_contraction_velocity = m->max_contraction_velocity,
        .n_params = m->n_params,
        .param_names = names,
        .param_values = values,
        .active_force_length = m->has_active_force_length ? &m->active_force_length : NULL,
        .passive_force_length = m->has_passive_force_length ? &m->passive_force_length : NULL,
        .tendon_force_length = m->has_tendon_force_length ? &m->tendon_force_length : NULL,
        .force_velocity = m->has_force_velocity ? &m->force_velocity : NULL,
    };
    int rc = tlbf_muscle_create(&in, out, err);
    free(names);
    free(values);
    return rc;
}

/* The method is a property of a muscle's wrap, not of the object: an
 * ellipsoid wrapped by another method gets a copy of its surface. */
static int surface_with_method(tlbf_muscle_set *set, int s, tlbf_wrap_method method)
{
    if (set->surfaces[s].type != TLBF_WRAP_ELLIPSOID || set->surfaces[s].method == method) return s;
    for (int k = 0; k < set->n_surfaces; ++k)
        if (set->surfaces[k].name == set->surfaces[s].name && set->surfaces[k].method == method)
            return k;
    set->surfaces[set->n_surfaces] = set->surfaces[s];
    set->surfaces[set->n_surfaces].method = method;
    return set->n_surfaces++;
}

/* The layout and buffers of muscle mi's path. */
static int build_path(tlbf_muscle_set *set, int mi, tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(set->sys);
    const tlbf_muscle_desc *m = &d->muscles[mi];
    tlbf_msys_path *p = &set->paths[mi];
    int rc = check_path(d, m, err);
    if (rc) return rc;
    p->desc_index = mi;
    int nw = 0;
    for (int k = 0; k < m->n_wraps; ++k)
        nw += set->surface_of_object[m->wraps[k].wrap_object] >= 0;
    int np = m->n_points, npoly = np + MSYS_POLYLINE_PER_WRAP * nw;
    p->wraps = calloc((size_t)nw + 1, sizeof *p->wraps);
    p->wrap_object = calloc((size_t)nw + 1, sizeof *p->wrap_object);
    p->active = calloc((size_t)np, sizeof *p->active);
    p->points = calloc(3 * (size_t)np, sizeof *p->points);
    p->wrap_pose = calloc((size_t)nw + 1, sizeof *p->wrap_pose);
    p->point_force = calloc(3 * (size_t)np, sizeof *p->point_force);
    p->wrap_force = calloc(6 * (size_t)nw + 1, sizeof *p->wrap_force);
    p->contact = calloc((size_t)nw + 1, sizeof *p->contact);
    p->polyline = calloc(3 * (size_t)npoly, sizeof *p->polyline);
    if (!p->wraps || !p->wrap_object || !p->active || !p->points || !p->wrap_pose ||
        !p->point_force || !p->wrap_force || !p->contact || !p->polyline)
        return tlbf_error_set(err, TLBF_ENOMEM, "muscle '%s': out of memory", m->name);
    nw = 0;
    for (int k = 0; k < m->n_wraps; ++k) {
        const tlbf_path_wrap_desc *wd = &m->wraps[k];
        int s = set->surface_of_object[wd->wrap_object];
        if (s < 0) continue;
        tlbf_wrap_surface surf;
        tlbf_path_wrap pw;
        if ((rc = tlbf_path_wrap_surface(d, mi, k, &surf, &pw, err)))
            return element_prefix(d, wd->loc.line > 0 ? wd->loc : m->loc, err);
        pw.surface = surface_with_method(set, s, surf.method);
        p->wraps[nw] = pw;
        p->wrap_object[nw++] = wd->wrap_object;
    }
    p->layout =
        (tlbf_path_layout){.name = m->name, .n_points = np, .n_wraps = nw, .wraps = p->wraps};
    p->in = (tlbf_path_input){.active = p->active, .points = p->points, .wrap_pose = p->wrap_pose};
    p->out = (tlbf_path_solution){.point_force = p->point_force,
                                  .wrap_force = p->wrap_force,
                                  .wrap_contact = p->contact,
                                  .polyline = p->polyline,
                                  .max_polyline = npoly};
    for (int k = 0; k < np; ++k)
        if (m->points[k].type == TLBF_POINT_MOVING) set->has_moving = 1;
    return build_muscle(d, m, &set->muscles[mi], err);
}

static int build_surfaces(tlbf_muscle_set *set, tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(set->sys);
    int n_uses = 0; /* room for the ellipsoid copies of surface_with_method */
    for (int i = 0; i < d->n_muscles; ++i)
        n_uses += d->muscles[i].n_wraps;
    set->surfaces = calloc((size_t)d->n_wrap_objects + n_uses + 1, sizeof *set->surfaces);
    set->surface_of_object = calloc((size_t)d->n_wrap_objects + 1, sizeof *set->surface_of_object);
    set->wrap_frame = calloc((size_t)d->n_wrap_objects + 1, sizeof *set->wrap_frame);
    if (!set->surfaces || !set->surface_of_object || !set->wrap_frame)
        return tlbf_error_set(err, TLBF_ENOMEM, "muscle set: out of memory");
    for (int w = 0; w < d->n_wrap_objects; ++w) {
        set->surface_of_object[w] = -1;
        tlbf_sys_frame_to_transform(&d->wrap_objects[w].frame, &set->wrap_frame[w]);
        if (!d->wrap_objects[w].active) continue;
        if (tlbf_wrap_object_surface(d, w, &set->surfaces[set->n_surfaces], err))
            return element_prefix(d, d->wrap_objects[w].loc, err);
        set->surface_of_object[w] = set->n_surfaces++;
    }
    return 0;
}

/* Bodies deepest first, and which bodies' frame Jacobians give their
 * parent's: a dynamic body whose joint has no kinematic-only coordinate
 * moves with its parent in every column but its own joint's
 * (muscle_paths.c derives the parent's Jacobian from it). */
static void body_order(tlbf_muscle_set *set)
{
    const tlbf_system *sys = set->sys;
    const tlbf_model_desc *d = &sys->desc;
    int nb = set->nb, k = 0;
    int max_depth = 0;
    for (int b = 1; b < nb; ++b) {
        int depth = 0;
        for (int c = b; c > 0; c = d->joints[sys->body_joint[c]].parent)
            ++depth;
        max_depth = depth > max_depth ? depth : max_depth;
    }
    for (int depth = max_depth; depth >= 0; --depth)
        for (int b = 0; b < nb; ++b) {
            int db = 0;
            for (int c = b; c > 0; c = d->joints[sys->body_joint[c]].parent)
                ++db;
            if (db == depth) set->depth_order[k++] = b;
        }
    for (int b = 1; b < nb; ++b) {
        const tlbf_joint_desc *j = &d->joints[sys->body_joint[b]];
        int ok = sys->body_to_sb[b] >= 0 && j->parent > 0 && sys->body_to_sb[j->parent] >= 0;
        for (int a = 0; ok && a < j->n_coords; ++a)
            ok = sys->coord_kind[j->coords[a]] != COORD_KINEMATIC;
        for (int a = 0; ok && j->type == TLBF_JOINT_CUSTOM && a < 6; ++a)
            for (int m = 0; ok && m < j->axes[a].n_coords; ++m) {
                int c = j->axes[a].coords[m], own = 0;
                for (int e = 0; e < j->n_coords; ++e)
                    own |= j->coords[e] == c;
                ok = own; /* an axis driven by another joint's coordinate */
            }
        set->derives_parent[b] = (unsigned char)ok;
    }
}

/* Independent and dependent system coordinates, and the workspaces of an
 * evaluation. */
static int build_workspaces(tlbf_muscle_set *set, tlbf_error *err)
{
    const tlbf_system *sys = set->sys;
    int n = set->n, nc = set->nc, r = set->r;
    int ndep = 0;
    for (int i = 0; i < n; ++i)
        ndep += tlbf_system_coordinate_is_dependent(sys, i);
    if (ndep != nc)
        return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                              "muscle set: %d constraint rows but %d coupled coordinates; the "
                              "constraint basis needs one dependent coordinate per row",
                              nc, ndep);
    set->p = n - nc;
    size_t nb = (size_t)set->nb, nd = (size_t)set->nd;
    set->qd = calloc(nd + 1, sizeof *set->qd);
    set->pose = calloc(nb, sizeof *set->pose);
    set->pose_done = calloc(nb, sizeof *set->pose_done);
    set->wrench = calloc(6 * (size_t)r * nb + 1, sizeof *set->wrench);
    set->wrench_used = calloc((size_t)r * nb + 1, sizeof *set->wrench_used);
    set->g_desc = calloc(nd * r + 1, sizeof *set->g_desc);
    set->Jb = calloc(6 * (size_t)n * nb + 1, sizeof *set->Jb);
    set->J_done = calloc(nb + 1, sizeof *set->J_done);
    set->depth_order = calloc(nb + 1, sizeof *set->depth_order);
    set->derives_parent = calloc(nb + 1, sizeof *set->derives_parent);
    set->length = calloc((size_t)r + 1, sizeof *set->length);
    set->L = calloc((size_t)r * n + 1, sizeof *set->L);
    set->u = calloc((size_t)n + 1, sizeof *set->u);
    set->solved = calloc((size_t)r + 1, sizeof *set->solved);
    set->indep = calloc((size_t)set->p + 1, sizeof *set->indep);
    set->dep = calloc((size_t)nc + 1, sizeof *set->dep);
    set->Phi = calloc((size_t)nc * n + 1, sizeof *set->Phi);
    set->A = calloc((size_t)nc * nc + 1, sizeof *set->A);
    set->X = calloc((size_t)nc * set->p + 1, sizeof *set->X);
    set->E = calloc((size_t)n * set->p + 1, sizeof *set->E);
    set->ipiv = calloc((size_t)nc + 1, sizeof *set->ipiv);
    if (!set->qd || !set->pose || !set->pose_done || !set->wrench || !set->wrench_used ||
        !set->g_desc || !set->Jb || !set->J_done || !set->depth_order || !set->derives_parent ||
        !set->length || !set->L || !set->u || !set->solved || !set->indep || !set->dep ||
        !set->Phi || !set->A || !set->X || !set->E || !set->ipiv)
        return tlbf_error_set(err, TLBF_ENOMEM, "muscle set: out of memory");
    body_order(set);
    int ki = 0, kd = 0;
    for (int i = 0; i < n; ++i) {
        if (tlbf_system_coordinate_is_dependent(sys, i))
            set->dep[kd++] = i;
        else
            set->indep[ki++] = i;
    }
    return 0;
}

static int build_engine(tlbf_muscle_set *set, tlbf_error *err)
{
    if (set->engine != TLBF_PATHS_SIMBODY) return 0;
    tlbf_path_layout *layouts = calloc((size_t)set->r + 1, sizeof *layouts);
    if (!layouts) return tlbf_error_set(err, TLBF_ENOMEM, "muscle set: out of memory");
    for (int i = 0; i < set->r; ++i)
        layouts[i] = set->paths[i].layout;
    int rc =
        tlbf_sb_paths_create(set->n_surfaces, set->surfaces, set->r, layouts, &set->sb_paths, err);
    free(layouts);
    return rc;
}

int tlbf_muscle_set_create(const tlbf_system *sys, tlbf_path_engine engine, tlbf_muscle_set **out,
                           tlbf_error *err)
{
    if (!out) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_muscle_set_create: NULL output");
    *out = NULL;
    if (!sys) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_muscle_set_create: NULL system");
    if (!tlbf_path_engine_name(engine))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "tlbf_muscle_set_create: unknown path engine %d (analytic or "
                              "simbody)",
                              (int)engine);
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    tlbf_muscle_set *set = calloc(1, sizeof *set);
    if (!set) return tlbf_error_set(err, TLBF_ENOMEM, "muscle set: out of memory");
    set->sys = sys;
    set->engine = engine;
    set->r = d->n_muscles;
    set->n = tlbf_system_n(sys);
    set->nc = tlbf_system_nc(sys);
    set->nd = d->n_coords;
    set->nb = d->n_bodies;
    set->paths = calloc((size_t)set->r + 1, sizeof *set->paths);
    set->muscles = calloc((size_t)set->r + 1, sizeof *set->muscles);
    int rc = set->paths && set->muscles
        ? 0
        : tlbf_error_set(err, TLBF_ENOMEM, "muscle set: out of memory");
    if (!rc) rc = build_surfaces(set, err);
    for (int i = 0; !rc && i < set->r; ++i)
        rc = build_path(set, i, err);
    if (!rc) rc = build_workspaces(set, err);
    if (!rc) rc = tlbf_msys_kinematics_init(set, err);
    if (!rc) rc = build_engine(set, err);
    if (rc) {
        tlbf_muscle_set_free(set);
        return rc;
    }
    *out = set;
    return 0;
}

static void free_path(tlbf_msys_path *p)
{
    free(p->wraps);
    free(p->wrap_object);
    free(p->active);
    free(p->points);
    free(p->wrap_pose);
    free(p->point_force);
    free(p->wrap_force);
    free(p->contact);
    free(p->polyline);
}

void tlbf_muscle_set_free(tlbf_muscle_set *set)
{
    if (!set) return;
    if (set->sb_paths) tlbf_sb_paths_free(set->sb_paths);
    for (int i = 0; set->paths && i < set->r; ++i)
        free_path(&set->paths[i]);
    for (int i = 0; set->muscles && i < set->r; ++i)
        tlbf_muscle_free(set->muscles[i]);
    free(set->paths);
    free(set->muscles);
    free(set->surfaces);
    free(set->surface_of_object);
    free(set->wrap_frame);
    void *ws[] = {set->qd,     set->pose, set->pose_done, set->wrench,      set->wrench_used,
                  set->g_desc, set->Jb,   set->J_done,    set->depth_order, set->derives_parent,
                  set->length, set->L,    set->u,         set->indep,       set->dep,
                  set->Phi,    set->A,    set->X,         set->E,           set->ipiv,
                  set->solved, set->tree_order, set->X_PF, set->X_MB};
    for (size_t k = 0; k < sizeof ws / sizeof ws[0]; ++k)
        free(ws[k]);
    free(set);
}

int tlbf_muscle_set_count(const tlbf_muscle_set *set)
{
    return set ? set->r : 0;
}

tlbf_path_engine tlbf_muscle_set_engine(const tlbf_muscle_set *set)
{
    return set->engine;
}

const tlbf_system *tlbf_muscle_set_system(const tlbf_muscle_set *set)
{
    return set ? set->sys : NULL;
}

const tlbf_muscle_desc *tlbf_muscle_set_desc(const tlbf_muscle_set *set, int i)
{
    if (!set || i < 0 || i >= set->r) return NULL;
    return &tlbf_system_desc(set->sys)->muscles[set->paths[i].desc_index];
}

const tlbf_muscle *tlbf_muscle_set_muscle(const tlbf_muscle_set *set, int i)
{
    return set && i >= 0 && i < set->r ? set->muscles[i] : NULL;
}

int tlbf_muscle_set_find(const tlbf_muscle_set *set, const char *name)
{
    for (int i = 0; set && name && i < set->r; ++i)
        if (!strcmp(tlbf_muscle_set_desc(set, i)->name, name)) return i;
    return -1;
}

int tlbf_muscle_set_n_independent(const tlbf_muscle_set *set)
{
    return set ? set->p : 0;
}

int tlbf_muscle_set_independent(const tlbf_muscle_set *set, int k)
{
    return set && k >= 0 && k < set->p ? set->indep[k] : -1;
}

int tlbf_muscle_set_summary(const tlbf_muscle_set *set, int i, tlbf_muscle_summary *out,
                            tlbf_error *err)
{
    const tlbf_muscle_desc *m = tlbf_muscle_set_desc(set, i);
    if (!m || !out)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_muscle_set_summary: no muscle %d", i);
    const tlbf_model_desc *d = tlbf_system_desc(set->sys);
    memset(out, 0, sizeof *out);
    out->name = m->name;
    out->class_name = m->class_name;
    out->max_isometric_force = m->max_isometric_force;
    out->optimal_fiber_length = m->optimal_fiber_length;
    out->tendon_slack_length = m->tendon_slack_length;
    out->pennation_angle = m->pennation_angle;
    out->max_contraction_velocity = m->max_contraction_velocity;
    out->n_points = m->n_points;
    for (int k = 0; k < m->n_points; ++k) {
        out->n_conditional += m->points[k].type == TLBF_POINT_CONDITIONAL;
        out->n_moving += m->points[k].type == TLBF_POINT_MOVING;
    }
    out->n_wraps = set->paths[i].layout.n_wraps;
    out->first_body = d->bodies[m->points[0].body].name;
    out->last_body = d->bodies[m->points[m->n_points - 1].body].name;
    return 0;
}

const int *tlbf_muscle_path_contacts(const tlbf_muscle_set *set, int i, int *n_wraps)
{
    if (!set || i < 0 || i >= set->r) {
        if (n_wraps) *n_wraps = 0;
        return NULL;
    }
    if (n_wraps) *n_wraps = set->paths[i].layout.n_wraps;
    return set->paths[i].contact;
}

unsigned long long tlbf_muscle_path_contact_mask(const tlbf_muscle_set *set, int i)
{
    int nw = 0;
    const int *c = tlbf_muscle_path_contacts(set, i, &nw);
    unsigned long long mask = 0;
    for (int k = 0; c && k < nw && k < 32; ++k)
        if (c[k]) mask |= 1ULL << k;
    if (!c) return 0;
    /* conditional points in the path change its structure as a touch does */
    const tlbf_muscle_desc *m = tlbf_muscle_set_desc(set, i);
    const tlbf_msys_path *p = &set->paths[i];
    int cond = 0;
    for (int k = 0, a = 0; k < m->n_points && cond < 32; ++k) {
        while (a < p->in.n_active && p->active[a] < k)
            ++a;
        if (m->points[k].type != TLBF_POINT_CONDITIONAL) continue;
        if (a < p->in.n_active && p->active[a] == k) mask |= 1ULL << (32 + cond);
        ++cond;
    }
    return mask;
}

const double *tlbf_muscle_path_polyline(const tlbf_muscle_set *set, int i, int *n_points)
{
    if (!set || i < 0 || i >= set->r) {
        if (n_points) *n_points = 0;
        return NULL;
    }
    if (n_points) *n_points = set->paths[i].out.n_polyline;
    return set->paths[i].polyline;
}

int tlbf_muscle_set_arc_samples(tlbf_muscle_set *set, int arc_samples, tlbf_error *err)
{
    if (!set || arc_samples < 1 || arc_samples > TLBF_MUSCLE_MAX_ARC_SAMPLES)
        return tlbf_error_set(err, TLBF_EINVAL, "%d samples per wrapped arc (1 to %d)",
                              arc_samples, TLBF_MUSCLE_MAX_ARC_SAMPLES);
    const int per_wrap = arc_samples + 2 > MSYS_POLYLINE_PER_WRAP ? arc_samples + 2
                                                                  : MSYS_POLYLINE_PER_WRAP;
    for (int i = 0; i < set->r; ++i) {
        tlbf_msys_path *p = &set->paths[i];
        const int npoly = p->layout.n_points + per_wrap * p->layout.n_wraps;
        double *poly = realloc(p->polyline, 3 * (size_t)npoly * sizeof *poly);
        if (!poly) return tlbf_error_set(err, TLBF_ENOMEM, "polylines: out of memory");
        p->polyline = p->out.polyline = poly;
        p->out.max_polyline = npoly;
        p->out.n_polyline = 0;
    }
    set->arc_samples = arc_samples;
    return TLBF_OK;
}

int tlbf_muscle_path_solved(const tlbf_muscle_set *set, int i)
{
    return set && i >= 0 && i < set->r ? set->solved[i] : 0;
}
