/* wrap_path.c - the analytic path engine: OpenSim's GeometryPath wrap
 * algorithm over ground-frame points and surface poses, the path's length,
 * the forces a unit tension exerts on points and surfaces, and a polyline
 * (docs/paths.md, "The analytic engine").
 *
 * Hand-written: no packaged library does OpenSim-style wrapping. As in
 * OpenSim's applyWrapObjects, each wrap in turn takes the segment of the
 * current path (points and the tangent points of the wraps before it) in
 * its point range that it must wrap (the first that pierces it) or, failing
 * that, the one whose wrap adds least length; with two or more wraps the
 * passes repeat until the tangent points settle. The path is then locally
 * shortest, so the unit tension along each straight segment is exactly
 * -dl/dx (envelope theorem). No allocation: the path lives on the stack. */
#include "tlbf_muscle.h"
#include "wrap_internal.h"

#include <math.h>
#include <string.h>

/* max_frozen_passes: wraps sharing one segment converge linearly, at
 * ratios up to about 0.9 seen on the shoulder */
enum {
    max_nodes = TLBF_WRAP_MAX_POINTS + 2 * TLBF_WRAP_MAX_WRAPS,
    max_passes = 100,
    max_frozen_passes = 2000
};

/* A node of the current path: an active point k >= 0, or the tangent point
 * j (0, 1) of wrap w, coded -(2 w + j) - 1. */
static int tangent_node(int w, int j)
{
    return -(2 * w + j) - 1;
}
static int node_wrap(int node)
{
    return node >= 0 ? -1 : (-node - 1) / 2;
}

typedef struct path_state {
    const tlbf_wrap_surface *surfaces;
    const tlbf_path_layout *layout;
    const tlbf_path_input *in;
    int nodes[max_nodes];
    int n_nodes;
    wrap_arc arcs[TLBF_WRAP_MAX_WRAPS];
    int contact[TLBF_WRAP_MAX_WRAPS];
} path_state;

static const char *name_of(const char *name)
{
    return name && name[0] ? name : "(unnamed)";
}

static const double *node_position(const path_state *ps, int node)
{
    if (node >= 0) return ps->in->points + 3 * node;
    const int w = node_wrap(node);
    return (-node - 1) % 2 == 0 ? ps->arcs[w].t1 : ps->arcs[w].t2;
}

static double distance3(const double a[3], const double b[3])
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                (a[2] - b[2]) * (a[2] - b[2]));
}

/* Both nodes are the two tangent points of one wrap: the segment is an arc. */
static int is_arc(int a, int b)
{
    return a < 0 && b < 0 && node_wrap(a) == node_wrap(b);
}

static double path_length(const path_state *ps)
{
    double length = 0.0;
    for (int i = 0; i + 1 < ps->n_nodes; ++i) {
        const int a = ps->nodes[i], b = ps->nodes[i + 1];
        length += is_arc(a, b) ? ps->arcs[node_wrap(a)].length
                               : distance3(node_position(ps, a), node_position(ps, b));
    }
    return length;
}

static wrap_status wrap_line(const tlbf_wrap_surface *s, const tlbf_pose *pose, const double a[3],
                             const double b[3], wrap_arc *arc)
{
    switch (s->type) {
    case TLBF_WRAP_SPHERE: return wrap_line_sphere(s, pose, a, b, arc);
    case TLBF_WRAP_CYLINDER: return wrap_line_cylinder(s, pose, a, b, arc);
    case TLBF_WRAP_ELLIPSOID: return wrap_line_ellipsoid(s, pose, a, b, arc);
    default: return wrap_line_torus(s, pose, a, b, arc);
    }
}

static void remove_wrap_nodes(path_state *ps, int w)
{
    for (int i = 0; i + 1 < ps->n_nodes; ++i) {
        if (ps->nodes[i] == tangent_node(w, 0)) {
            memmove(ps->nodes + i, ps->nodes + i + 2,
                    (size_t)(ps->n_nodes - i - 2) * sizeof ps->nodes[0]);
            ps->n_nodes -= 2;
            return;
        }
    }
}

/* OpenSim's point range: the first and last active listed points within
 * [first_point, last_point] (-1 = the path's end), as positions in the
 * current path. Returns 0 when the range holds no active point. */
static int range_positions(const path_state *ps, const tlbf_path_wrap *wrap, int *start, int *end)
{
    const int lo = wrap->first_point < 0 ? 0 : wrap->first_point;
    const int hi = wrap->last_point < 0 ? ps->layout->n_points - 1 : wrap->last_point;
    int first = -1, last = -1;
    for (int k = 0; k < ps->in->n_active; ++k) {
        const int listed = ps->in->active[k];
        if (listed >= lo && listed <= hi) {
            if (first < 0) first = k;
            last = k;
        }
    }
    if (first < 0) return 0;
    *start = *end = -1;
    for (int i = 0; i < ps->n_nodes; ++i) {
        if (ps->nodes[i] == first) *start = i;
        if (ps->nodes[i] == last) *end = i;
    }
    return *start >= 0 && *end >= 0;
}

/* One wrap, one pass: remove its tangent points, find its segment, put the
 * new tangent points in. Returns the status of the last segment tried. */
static wrap_status apply_wrap(path_state *ps, int w)
{
    const tlbf_path_wrap *wrap = &ps->layout->wraps[w];
    const tlbf_wrap_surface *surface = &ps->surfaces[wrap->surface];
    const tlbf_pose *pose = &ps->in->wrap_pose[w];
    remove_wrap_nodes(ps, w);
    ps->contact[w] = 0;
    int start, end;
    if (!range_positions(ps, wrap, &start, &end)) return WRAP_NONE;
    wrap_status last = WRAP_NONE;
    int best_at = -1;
    double least = INFINITY;
    wrap_arc candidate;
    for (int i = start; i < end; ++i) {
        const int a = ps->nodes[i], b = ps->nodes[i + 1];
        if (is_arc(a, b)) continue;
        const double *pa = node_position(ps, a), *pb = node_position(ps, b);
        last = wrap_line(surface, pose, pa, pb, &candidate);
        if (last == WRAP_FAILED) return last;
        if (last == WRAP_MANDATORY) {
            ps->arcs[w] = candidate;
            best_at = i;
            break;
        }
        if (last == WRAP_WRAPPED) {
            const double change = distance3(pa, candidate.t1) + candidate.length +
                distance3(candidate.t2, pb) - distance3(pa, pb);
            if (change < least) {
                least = change;
                ps->arcs[w] = candidate;
                best_at = i;
            }
        }
    }
    if (best_at >= 0) {
        memmove(ps->nodes + best_at + 3, ps->nodes + best_at + 1,
                (size_t)(ps->n_nodes - best_at - 1) * sizeof ps->nodes[0]);
        ps->nodes[best_at + 1] = tangent_node(w, 0);
        ps->nodes[best_at + 2] = tangent_node(w, 1);
        ps->n_nodes += 2;
        ps->contact[w] = 1;
    }
    return last;
}

/* How far the wrap set moved in one pass: the largest tangent-point shift,
 * or infinity when a wrap touched down or lifted off. */
static double pass_change(const path_state *ps, const wrap_arc *before, const int *contact_before)
{
    double change = 0.0;
    for (int w = 0; w < ps->layout->n_wraps; ++w) {
        if (ps->contact[w] != contact_before[w]) return INFINITY;
        if (ps->contact[w])
            change = fmax(change,
                          fmax(distance3(ps->arcs[w].t1, before[w].t1),
                               distance3(ps->arcs[w].t2, before[w].t2)));
    }
    return change;
}

static int failed_wrap(path_state *ps, int w, tlbf_error *err)
{
    return tlbf_error_set(err, TLBF_ENUMERIC,
                          "path '%s': wrap surface '%s': no wrap could be computed (the "
                          "closest-point iteration did not converge, or the wrap plane is "
                          "degenerate)",
                          name_of(ps->layout->name),
                          name_of(ps->surfaces[ps->layout->wraps[w].surface].name));
}

/* One pass over all wraps in order; status[i] is order[i]'s. */
static int one_pass(path_state *ps, const int *order, wrap_status *status, tlbf_error *err)
{
    for (int i = 0; i < ps->layout->n_wraps; ++i) {
        status[i] = apply_wrap(ps, order[i]);
        if (status[i] == WRAP_FAILED) return failed_wrap(ps, order[i], err);
    }
    return TLBF_OK;
}

/* OpenSim's one re-ordering: when in the first pass the first wrap missed
 * and the second saw a point inside its surface, the two swap. */
static void maybe_swap(path_state *ps, int *order, const wrap_status *status)
{
    if (status[0] == WRAP_NONE && status[1] == WRAP_INSIDE) {
        order[0] = 1;
        order[1] = 0;
        remove_wrap_nodes(ps, 0);
        ps->contact[0] = 0;
    }
}

static void reset_path(path_state *ps, int *order)
{
    ps->n_nodes = ps->in->n_active;
    for (int k = 0; k < ps->in->n_active; ++k)
        ps->nodes[k] = k;
    memset(ps->contact, 0, sizeof ps->contact);
    for (int w = 0; w < ps->layout->n_wraps; ++w)
        order[w] = w;
}

/* With the contact set and each wrap's segment frozen, move the tangent
 * points until they settle: each wrap in contact re-wraps the segment
 * between its neighbours in the path; one that no longer wraps its
 * segment leaves the contact set. Returns 0 when settled, 1 when the
 * points keep moving. */
static int settle_frozen(path_state *ps, tlbf_error *err)
{
    const int n_wraps = ps->layout->n_wraps;
    for (int pass = 0; pass < max_frozen_passes; ++pass) {
        double change = 0.0;
        for (int w = 0; w < n_wraps; ++w) {
            if (!ps->contact[w]) continue;
            int at = 0;
            while (ps->nodes[at] != tangent_node(w, 0))
                ++at;
            wrap_arc arc;
            const wrap_status st =
                wrap_line(&ps->surfaces[ps->layout->wraps[w].surface], &ps->in->wrap_pose[w],
                          node_position(ps, ps->nodes[at - 1]),
                          node_position(ps, ps->nodes[at + 2]), &arc);
            if (st == WRAP_FAILED) return failed_wrap(ps, w, err);
            if (st != WRAP_WRAPPED && st != WRAP_MANDATORY) { /* it lets go: drop it */
                remove_wrap_nodes(ps, w);
                ps->contact[w] = 0;
                change = INFINITY;
                continue;
            }
            change = fmax(change, fmax(distance3(arc.t1, ps->arcs[w].t1),
                                       distance3(arc.t2, ps->arcs[w].t2)));
            ps->arcs[w] = arc;
        }
        if (change <= 1e-13 * (1.0 + path_length(ps))) return TLBF_OK;
    }
    return 1;
}

/* OpenSim's passes over the wraps; with two or more wraps until the contact
 * set is unchanged and the tangent points settle to round-off (a settled
 * path is what makes the forces exact). Where the passes cycle between
 * contact sets (wraps that take one segment in turn), OpenSim's own rule
 * decides: its passes from the start, stopped at the first length change
 * below 0.5 mm or after 8; that contact set is then settled with each wrap
 * kept on its segment (docs/paths.md). */
static int wrap_passes(path_state *ps, tlbf_error *err)
{
    const int n_wraps = ps->layout->n_wraps;
    int order[TLBF_WRAP_MAX_WRAPS];
    wrap_status status[TLBF_WRAP_MAX_WRAPS];
    reset_path(ps, order);
    int rc = one_pass(ps, order, status, err);
    if (rc || n_wraps < 2) return rc;
    maybe_swap(ps, order, status);
    for (int pass = 1; pass < max_passes; ++pass) {
        wrap_arc before[TLBF_WRAP_MAX_WRAPS];
        int contact_before[TLBF_WRAP_MAX_WRAPS];
        memcpy(before, ps->arcs, (size_t)n_wraps * sizeof before[0]);
        memcpy(contact_before, ps->contact, (size_t)n_wraps * sizeof contact_before[0]);
        if ((rc = one_pass(ps, order, status, err))) return rc;
        if (pass_change(ps, before, contact_before) <= 1e-13 * (1.0 + path_length(ps)))
            return TLBF_OK;
    }
    reset_path(ps, order);
    double last = INFINITY;
    for (int pass = 0; pass < 8; ++pass) {
        if ((rc = one_pass(ps, order, status, err))) return rc;
        const double length = path_length(ps);
        if (fabs(length - last) < 0.0005) break;
        last = length;
        if (pass == 0) maybe_swap(ps, order, status);
    }
    rc = settle_frozen(ps, err);
    if (rc <= 0) return rc;
    return tlbf_error_set(err, TLBF_ENUMERIC,
                          "path '%s': its %d wraps did not settle (the tangent points keep "
                          "moving, also with the contact set OpenSim's passes choose held fixed)",
                          name_of(ps->layout->name), n_wraps);
}

static void add_force(path_state *ps, tlbf_path_solution *out, int node, const double u[3])
{
    if (node >= 0) {
        for (int i = 0; i < 3; ++i)
            out->point_force[3 * node + i] += u[i];
        return;
    }
    const int w = node_wrap(node);
    const double *t = node_position(ps, node), *p = ps->in->wrap_pose[w].p;
    const double r[3] = {t[0] - p[0], t[1] - p[1], t[2] - p[2]};
    double *m = out->wrap_force + 6 * w, *f = m + 3;
    m[0] += r[1] * u[2] - r[2] * u[1];
    m[1] += r[2] * u[0] - r[0] * u[2];
    m[2] += r[0] * u[1] - r[1] * u[0];
    for (int i = 0; i < 3; ++i)
        f[i] += u[i];
}

/* A wrap whose length depends on its segment's ends beyond the tension
 * along the straight pieces (ellipsoid, torus: wrap_arc's grad_a, grad_b)
 * adds -grad to an end that is a path point, and +grad to the surface at
 * that point (the length depends only on the ends relative to the
 * surface). An end that is another wrap's tangent point would need that
 * wrap's tangent-point sensitivity: not carried (docs/paths.md). */
static void add_tilt_forces(path_state *ps, tlbf_path_solution *out, int w, int at)
{
    const wrap_arc *arc = &ps->arcs[w];
    const double *p = ps->in->wrap_pose[w].p;
    double *m = out->wrap_force + 6 * w, *f = m + 3;
    for (int side = 0; side < 2; ++side) {
        const int i = side ? at + 2 : at - 1;
        if (i < 0 || i >= ps->n_nodes || ps->nodes[i] < 0) continue;
        const double *g = side ? arc->grad_b : arc->grad_a;
        const double *x = node_position(ps, ps->nodes[i]);
        const double r[3] = {x[0] - p[0], x[1] - p[1], x[2] - p[2]};
        for (int k = 0; k < 3; ++k) {
            out->point_force[3 * ps->nodes[i] + k] -= g[k];
            f[k] += g[k];
        }
        m[0] += r[1] * g[2] - r[2] * g[1];
        m[1] += r[2] * g[0] - r[0] * g[2];
        m[2] += r[0] * g[1] - r[1] * g[0];
    }
}

/* Unit tension along every straight segment pulls each end towards the
 * other; a wrapped surface takes the pulls at its two tangent points. A
 * segment of zero length pulls nowhere (its direction is undefined). */
static void unit_tension_forces(path_state *ps, tlbf_path_solution *out)
{
    memset(out->point_force, 0, (size_t)ps->layout->n_points * 3 * sizeof(double));
    if (ps->layout->n_wraps > 0) {
        memset(out->wrap_force, 0, (size_t)ps->layout->n_wraps * 6 * sizeof(double));
        memcpy(out->wrap_contact, ps->contact, (size_t)ps->layout->n_wraps * sizeof(int));
    }
    for (int i = 0; i + 1 < ps->n_nodes; ++i) {
        const int a = ps->nodes[i], b = ps->nodes[i + 1];
        if (is_arc(a, b)) continue;
        const double *pa = node_position(ps, a), *pb = node_position(ps, b);
        const double d = distance3(pa, pb);
        if (!(d > 0.0)) continue;
        double u[3];
        for (int k = 0; k < 3; ++k)
            u[k] = (pb[k] - pa[k]) / d;
        add_force(ps, out, a, u);
        for (int k = 0; k < 3; ++k)
            u[k] = -u[k];
        add_force(ps, out, b, u);
    }
    for (int i = 0; i + 1 < ps->n_nodes; ++i)
        if (is_arc(ps->nodes[i], ps->nodes[i + 1]) && (-ps->nodes[i] - 1) % 2 == 0)
            add_tilt_forces(ps, out, node_wrap(ps->nodes[i]), i);
}

static int fill_polyline(const path_state *ps, tlbf_path_solution *out, tlbf_error *err)
{
    out->n_polyline = 0;
    if (!out->polyline) return TLBF_OK;
    int n = 0;
    for (int i = 0; i < ps->n_nodes; ++i) {
        const int a = ps->nodes[i];
        const int arc = i + 1 < ps->n_nodes && is_arc(a, ps->nodes[i + 1]);
        if (n + 1 + (arc ? TLBF_WRAP_ARC_SAMPLES : 0) > out->max_polyline)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "path '%s': the polyline needs more than %d points (give "
                                  "TLBF_WRAP_POLYLINE_MAX(n_points, n_wraps))",
                                  name_of(ps->layout->name), out->max_polyline);
        memcpy(out->polyline + 3 * n++, node_position(ps, a), 3 * sizeof(double));
        if (!arc) continue;
        const int w = node_wrap(a);
        for (int s = 1; s <= TLBF_WRAP_ARC_SAMPLES; ++s)
            wrap_arc_point(&ps->arcs[w], &ps->in->wrap_pose[w],
                           (double)s / (TLBF_WRAP_ARC_SAMPLES + 1), out->polyline + 3 * n++);
    }
    out->n_polyline = n;
    return TLBF_OK;
}

int tlbf_wrap_path_solve(const tlbf_wrap_surface *surfaces, const tlbf_path_layout *layout,
                         const tlbf_path_input *in, tlbf_path_solution *out, tlbf_error *err)
{
    int rc = wrap_check_input(surfaces, layout, in, out, err);
    if (rc) return rc;
    path_state ps;
    ps.surfaces = surfaces;
    ps.layout = layout;
    ps.in = in;
    ps.n_nodes = in->n_active;
    for (int k = 0; k < in->n_active; ++k)
        ps.nodes[k] = k;
    memset(ps.contact, 0, sizeof ps.contact);
    memset(ps.arcs, 0, (size_t)layout->n_wraps * sizeof ps.arcs[0]);
    rc = wrap_passes(&ps, err);
    if (rc) return rc;
    out->length = path_length(&ps);
    if (!isfinite(out->length))
        return tlbf_error_set(err, TLBF_ENUMERIC, "path '%s': the length is not finite",
                              name_of(layout->name));
    unit_tension_forces(&ps, out);
    return fill_polyline(&ps, out, err);
}
