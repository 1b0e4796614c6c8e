/* wrap_internal.h - private to muscles/wrap_*.c: one wrap surface against
 * one straight path segment, in OpenSim's terms (docs/paths.md, "The
 * analytic engine"). */
#ifndef TLBF_WRAP_INTERNAL_H
#define TLBF_WRAP_INTERNAL_H

#include "tlbf_muscle.h"

/* OpenSim's WrapObject outcomes of wrapping one segment. */
typedef enum wrap_status {
    WRAP_NONE = 0,  /* the segment misses the surface (or is on the wrong side) */
    WRAP_INSIDE,    /* an end point is inside the surface: no wrap, straight line */
    WRAP_WRAPPED,   /* a possible wrap (quadrant rules), chosen by least length change */
    WRAP_MANDATORY, /* the segment pierces the surface: this segment must wrap */
    WRAP_FAILED     /* an iteration did not converge: an error, not a number */
} wrap_status;

/* One wrap of one segment: tangent points and the surface arc between them.
 * The arc in the surface frame S is
 *     x(u) = o + radius (cos(phi1 + u sweep) e1 + sin(phi1 + u sweep) e2) + (z1 + u dz) e3,
 * u in [0, 1]; e3 = 0 for the sphere, the axis for the cylinder (a helix). */
typedef struct wrap_arc {
    double t1[3], t2[3]; /* tangent points in ground, in path order */
    double length;       /* along the surface, >= 0 */
    double o[3], e1[3], e2[3], e3[3];
    double radius, phi1, sweep, z1, dz;
    /* In ground, the part of d(length)/d(segment end) that the unit tension
     * along the straight pieces does not carry: the ellipsoid's wrap plane
     * and the torus's cylinder move with the ends (zero for the sphere and
     * the cylinder, whose wraps are shortest paths). */
    double grad_a[3], grad_b[3];
} wrap_arc;

/* A wrap of the plane points a -> b (relative to a circle's centre) over
 * the circle of radius r, turning in direction sigma (+1 counter-clockwise):
 * tangent lengths, start angle, arc (>= 0). */
typedef struct circle_wrap {
    int sigma;
    double phi1, arc, ta, tb;
} circle_wrap;

/* Of the two ways round, the shorter one; with allowed (an in-plane
 * direction, or NULL) the one whose arc midpoint lies furthest along it. */
void wrap_circle_choose(const double a[2], const double b[2], double r, const double *allowed,
                        circle_wrap *out);

/* The way round that passes on the side of the line a -> b where c lies. */
void wrap_circle_through(const double a[2], const double b[2], double r, const double c[2],
                         circle_wrap *out);

/* x_S = R^T (x_G - p) */
void wrap_to_surface(const tlbf_pose *pose, const double g[3], double s[3]);

/* Wrap the segment a -> b (ground) over a sphere or a cylinder at pose. */
wrap_status wrap_line_sphere(const tlbf_wrap_surface *surface, const tlbf_pose *pose,
                             const double a[3], const double b[3], wrap_arc *arc);
wrap_status wrap_line_cylinder(const tlbf_wrap_surface *surface, const tlbf_pose *pose,
                               const double a[3], const double b[3], wrap_arc *arc);

/* The same over an ellipsoid, with OpenSim's methods for the wrap plane. */
wrap_status wrap_line_ellipsoid(const tlbf_wrap_surface *surface, const tlbf_pose *pose,
                                const double a[3], const double b[3], wrap_arc *arc);

/* The same over a torus, as OpenSim's WrapTorus: a cylinder of the tube's
 * radius placed at the ring point closest to the segment's line. */
wrap_status wrap_line_torus(const tlbf_wrap_surface *surface, const tlbf_pose *pose,
                            const double a[3], const double b[3], wrap_arc *arc);

/* The point of the arc at u in [0, 1], in ground. */
void wrap_arc_point(const wrap_arc *arc, const tlbf_pose *pose, double u, double out[3]);

/* Everything tlbf_wrap_path_solve needs checked before it solves: counts,
 * indices, finite numbers, rotations, surface sizes (wrap_check.c). */
int wrap_check_input(const tlbf_wrap_surface *surfaces, const tlbf_path_layout *layout,
                     const tlbf_path_input *in, const tlbf_path_solution *out, tlbf_error *err);

#endif
