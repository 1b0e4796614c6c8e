/* wrap_surfaces.c - one straight path segment against one sphere or
 * cylinder, with OpenSim's rules for when a segment wraps (WrapSphere,
 * WrapCylinder: intersection, quadrants, inside points) and exact shortest
 * paths for the wrap itself: a great-circle arc on the sphere, a helix on
 * the cylinder (docs/paths.md, "The analytic engine").
 *
 * Hand-written: no packaged library does OpenSim-style wrapping. Both
 * surfaces reduce to a circle in a plane: the great-circle plane through
 * the two end points, or the cylinder's cross-section (the helix is then
 * the straight line of the unrolled cylinder). */
#include "wrap_internal.h"

#include <math.h>
#include <string.h>

static const double two_pi = 6.283185307179586476925286766559;

/* OpenSim's DSIGN: zero counts as positive. */
static int dsign(double x)
{
    return x < 0.0 ? -1 : 1;
}

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* x_S = R^T (x_G - p) */
void wrap_to_surface(const tlbf_pose *pose, const double g[3], double s[3])
{
    const double d[3] = {g[0] - pose->p[0], g[1] - pose->p[1], g[2] - pose->p[2]};
    for (int j = 0; j < 3; ++j)
        s[j] = pose->R[3 * j] * d[0] + pose->R[1 + 3 * j] * d[1] + pose->R[2 + 3 * j] * d[2];
}

static void to_ground(const tlbf_pose *pose, const double s[3], double g[3])
{
    for (int i = 0; i < 3; ++i)
        g[i] = pose->p[i] + pose->R[i] * s[0] + pose->R[i + 3] * s[1] + pose->R[i + 6] * s[2];
}

void wrap_arc_point(const wrap_arc *arc, const tlbf_pose *pose, double u, double out[3])
{
    const double phi = arc->phi1 + u * arc->sweep;
    const double c = arc->radius * cos(phi), s = arc->radius * sin(phi), z = arc->z1 + u * arc->dz;
    double xs[3];
    for (int i = 0; i < 3; ++i)
        xs[i] = arc->o[i] + c * arc->e1[i] + s * arc->e2[i] + z * arc->e3[i];
    to_ground(pose, xs, out);
}

/* Both ways round: w[0] counter-clockwise, w[1] clockwise. */
static void circle_both(const double a[2], const double b[2], double r, circle_wrap w[2])
{
    const double ra = hypot(a[0], a[1]), rb = hypot(b[0], b[1]);
    const double alpha_a = acos(fmin(1.0, r / ra)), alpha_b = acos(fmin(1.0, r / rb));
    const double theta_a = atan2(a[1], a[0]);
    /* the angle from a to b counter-clockwise, in [0, 2 pi) */
    double ccw = atan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1]);
    if (ccw < 0.0) ccw += two_pi;
    for (int k = 0; k < 2; ++k) {
        w[k].sigma = k == 0 ? 1 : -1;
        w[k].phi1 = theta_a + w[k].sigma * alpha_a;
        w[k].arc = (k == 0 ? ccw : two_pi - ccw) - alpha_a - alpha_b;
        w[k].ta = sqrt(fmax(0.0, ra * ra - r * r));
        w[k].tb = sqrt(fmax(0.0, rb * rb - r * r));
    }
}

static void circle_pick(const circle_wrap *w, circle_wrap *out)
{
    *out = *w;
    if (out->arc < 0.0) /* round-off at tangency */
        out->arc = 0.0;
}

/* Of the two ways round, the shorter one; with a quadrant (allowed, the
 * in-plane direction of the allowed side, non-NULL) the one whose arc
 * midpoint lies furthest on the allowed side, as OpenSim's quadrant rules
 * intend. Only a way round with arc >= 0 is a wrap. */
void wrap_circle_choose(const double a[2], const double b[2], double r, const double *allowed,
                        circle_wrap *out)
{
    circle_wrap w[2];
    circle_both(a, b, r, w);
    int pick = w[0].arc <= w[1].arc ? 0 : 1;
    if (allowed && w[0].arc >= 0.0 && w[1].arc >= 0.0) {
        double score[2];
        for (int k = 0; k < 2; ++k) {
            const double mid = w[k].phi1 + w[k].sigma * 0.5 * w[k].arc;
            score[k] = cos(mid) * allowed[0] + sin(mid) * allowed[1];
        }
        if (score[0] != score[1]) pick = score[0] > score[1] ? 0 : 1;
    } else if (w[pick].arc < 0.0) {
        pick = 1 - pick;
    }
    circle_pick(&w[pick], out);
}

/* The way round that passes on the side of the line a -> b where c lies
 * (counter-clockwise passes on its right). */
void wrap_circle_through(const double a[2], const double b[2], double r, const double c[2],
                         circle_wrap *out)
{
    circle_wrap w[2];
    circle_both(a, b, r, w);
    const double side = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    circle_pick(&w[side < 0.0 ? 0 : 1], out);
}

/* OpenSim's quadrant rule for a segment that does not pierce the surface
 * but has at least one end on the allowed side: a possible wrap only when
 * the ends are on opposite sides and the closest point of the segment is on
 * the forbidden side. Returns WRAP_NONE or WRAP_WRAPPED. */
static wrap_status quadrant_miss(const tlbf_wrap_surface *s, const double a[3], const double b[3],
                                 const double closest[3])
{
    const int k = s->quadrant_axis;
    if (dsign(a[k]) != dsign(b[k]) && dsign(closest[k]) != s->quadrant_sign) return WRAP_WRAPPED;
    return WRAP_NONE;
}

/* The great-circle plane through a, b (surface frame): e1 along a, e2 in
 * the plane towards b. With a, the centre and b collinear every plane
 * through the line gives the same length; take the one holding the
 * quadrant axis, else the surface axis least aligned with a. */
static void sphere_plane(const tlbf_wrap_surface *s, const double a[3], const double b[3],
                         double e1[3], double e2[3])
{
    const double na = sqrt(dot3(a, a));
    double n[3];
    for (int i = 0; i < 3; ++i)
        e1[i] = a[i] / na;
    cross3(a, b, n);
    double nn = sqrt(dot3(n, n));
    if (nn <= 1e-12 * na * sqrt(dot3(b, b))) {
        int k = s->quadrant_axis;
        if (k < 0) {
            k = 0;
            for (int i = 1; i < 3; ++i)
                if (fabs(e1[i]) < fabs(e1[k])) k = i;
        }
        double axis[3] = {0.0, 0.0, 0.0};
        axis[k] = 1.0;
        cross3(e1, axis, n);
        nn = sqrt(dot3(n, n));
        if (nn <= 1e-12) { /* the line is the quadrant axis: any other axis */
            axis[k] = 0.0;
            axis[(k + 1) % 3] = 1.0;
            cross3(e1, axis, n);
            nn = sqrt(dot3(n, n));
        }
    }
    for (int i = 0; i < 3; ++i)
        n[i] /= nn;
    cross3(n, e1, e2);
}

wrap_status wrap_line_sphere(const tlbf_wrap_surface *s, const tlbf_pose *pose, const double ag[3],
                             const double bg[3], wrap_arc *arc)
{
    const double r = s->radius;
    double a[3], b[3], d[3];
    wrap_to_surface(pose, ag, a);
    wrap_to_surface(pose, bg, b);
    if (dot3(a, a) < r * r || dot3(b, b) < r * r) return WRAP_INSIDE;
    for (int i = 0; i < 3; ++i)
        d[i] = b[i] - a[i];
    /* OpenSim wraps a sphere only when the segment pierces it (both
     * intersections strictly inside the segment), whatever the quadrant. */
    const double qa = dot3(d, d), qb = 2.0 * dot3(a, d), qc = dot3(a, a) - r * r;
    const double disc = qb * qb - 4.0 * qa * qc;
    if (qa <= 0.0 || disc <= 0.0) return WRAP_NONE;
    const double l1 = (-qb - sqrt(disc)) / (2.0 * qa), l2 = (-qb + sqrt(disc)) / (2.0 * qa);
    if (!(l1 > 0.0 && l1 < 1.0 && l2 > 0.0 && l2 < 1.0)) return WRAP_NONE;
    const int k = s->quadrant_axis;
    wrap_status status = WRAP_MANDATORY;
    if (k >= 0 && dsign(a[k]) != s->quadrant_sign && dsign(b[k]) != s->quadrant_sign)
        status = WRAP_WRAPPED;

    memset(arc, 0, sizeof *arc);
    sphere_plane(s, a, b, arc->e1, arc->e2);
    const double a2[2] = {dot3(a, arc->e1), 0.0}, b2[2] = {dot3(b, arc->e1), dot3(b, arc->e2)};
    double allowed[2];
    if (k >= 0) {
        allowed[0] = s->quadrant_sign * arc->e1[k];
        allowed[1] = s->quadrant_sign * arc->e2[k];
    }
    circle_wrap w;
    wrap_circle_choose(a2, b2, r, k >= 0 ? allowed : NULL, &w);
    arc->radius = r;
    arc->phi1 = w.phi1;
    arc->sweep = w.sigma * w.arc;
    arc->length = r * w.arc;
    wrap_arc_point(arc, pose, 0.0, arc->t1);
    wrap_arc_point(arc, pose, 1.0, arc->t2);
    return status;
}

/* OpenSim's WrapCylinder decision: does the segment a -> b (surface frame)
 * wrap at all, and mandatorily? The cylinder is infinite for this test;
 * its length only matters once the tangent points are known. */
static wrap_status cylinder_status(const tlbf_wrap_surface *s, const double a[3], const double b[3])
{
    const double r = s->radius;
    const double dx = b[0] - a[0], dy = b[1] - a[1], dd = dx * dx + dy * dy;
    double t = dd > 0.0 ? -(a[0] * dx + a[1] * dy) / dd : 0.0;
    const double closest[3] = {a[0] + t * dx, a[1] + t * dy, a[2] + t * (b[2] - a[2])};
    const int pierces =
        dd > 0.0 && t > 0.0 && t < 1.0 && closest[0] * closest[0] + closest[1] * closest[1] < r * r;
    const int k = s->quadrant_axis;
    if (k < 0 || k == 2) /* a z quadrant does not constrain a cylinder's side */
        return pierces ? WRAP_MANDATORY : WRAP_NONE;
    if (dsign(a[k]) == s->quadrant_sign || dsign(b[k]) == s->quadrant_sign)
        return pierces ? WRAP_MANDATORY : quadrant_miss(s, a, b, closest);
    return WRAP_WRAPPED; /* both ends on the forbidden side: round the allowed one */
}

wrap_status wrap_line_cylinder(const tlbf_wrap_surface *s, const tlbf_pose *pose,
                               const double ag[3], const double bg[3], wrap_arc *arc)
{
    const double r = s->radius;
    double a[3], b[3];
    wrap_to_surface(pose, ag, a);
    wrap_to_surface(pose, bg, b);
    if (a[0] * a[0] + a[1] * a[1] < r * r || b[0] * b[0] + b[1] * b[1] < r * r) return WRAP_INSIDE;
    const wrap_status status = cylinder_status(s, a, b);
    if (status == WRAP_NONE) return status;

    const int k = s->quadrant_axis;
    double allowed[2] = {0.0, 0.0};
    if (k == 0 || k == 1) allowed[k] = s->quadrant_sign;
    circle_wrap w;
    wrap_circle_choose(a, b, r, (k == 0 || k == 1) ? allowed : NULL, &w);
    /* The helix is the straight line of the unrolled cylinder: the rise is
     * shared out in proportion to the planar lengths. */
    const double planar = w.ta + r * w.arc + w.tb, rise = b[2] - a[2];
    const double total = hypot(planar, rise);
    memset(arc, 0, sizeof *arc);
    arc->e1[0] = 1.0;
    arc->e2[1] = 1.0;
    arc->e3[2] = 1.0;
    arc->radius = r;
    arc->phi1 = w.phi1;
    arc->sweep = w.sigma * w.arc;
    arc->z1 = planar > 0.0 ? a[2] + rise * w.ta / planar : a[2];
    arc->dz = planar > 0.0 ? rise * r * w.arc / planar : 0.0;
    arc->length = planar > 0.0 ? total * r * w.arc / planar : 0.0;
    /* OpenSim: no wrap when both tangent points are beyond the cylinder's ends. */
    const double half = 0.5 * s->length, z2 = arc->z1 + arc->dz;
    if ((arc->z1 < -half || arc->z1 > half) && (z2 < -half || z2 > half)) return WRAP_NONE;
    wrap_arc_point(arc, pose, 0.0, arc->t1);
    wrap_arc_point(arc, pose, 1.0, arc->t2);
    return status;
}

/* d T / d x and d T / d y of the tangent point T = k x + s h e from x onto
 * the sphere of radius r in the plane of x, y and the centre (k = r^2 /
 * |x|^2, h = r sqrt(1 - k), e the unit vector of that plane normal to x
 * towards y, s the side), by directional derivatives: rows i, columns j of
 * Jx[i + 3 j]. Returns -1 when x, y and the centre are in line. */
static int sphere_tangent_jac(const double x[3], const double y[3], const double T[3], double r,
                              double Jx[9], double Jy[9])
{
    const double xx = dot3(x, x), yx = dot3(y, x), k = r * r / xx, h = r * sqrt(fmax(0.0, 1.0 - k));
    double w[3];
    for (int i = 0; i < 3; ++i)
        w[i] = y[i] - yx * x[i] / xx;
    const double nw = sqrt(dot3(w, w));
    if (!(nw > 1e-12 * sqrt(dot3(y, y))) || !(h > 0.0)) return -1;
    double e[3], off[3];
    for (int i = 0; i < 3; ++i) {
        e[i] = w[i] / nw;
        off[i] = T[i] - k * x[i];
    }
    const double s = dot3(off, e) < 0.0 ? -1.0 : 1.0;
    for (int col = 0; col < 6; ++col) {
        double dx[3] = {0.0, 0.0, 0.0}, dy[3] = {0.0, 0.0, 0.0};
        (col < 3 ? dx : dy)[col % 3] = 1.0;
        const double dxx = 2.0 * dot3(x, dx);
        const double dk = -r * r * dxx / (xx * xx);
        const double dh = r * (r * r * dxx / (xx * xx)) / (2.0 * sqrt(1.0 - k));
        const double dyx = dot3(dy, x) + dot3(y, dx);
        double dw[3], de[3];
        for (int i = 0; i < 3; ++i)
            dw[i] = dy[i] - (dyx * x[i] + yx * dx[i]) / xx + yx * x[i] * dxx / (xx * xx);
        const double ew = dot3(e, dw);
        for (int i = 0; i < 3; ++i)
            de[i] = (dw[i] - e[i] * ew) / nw;
        double *J = col < 3 ? Jx : Jy;
        for (int i = 0; i < 3; ++i)
            J[i + 3 * (col % 3)] = dk * x[i] + k * dx[i] + s * (dh * e[i] + h * de[i]);
    }
    return 0;
}

/* The cylinder's tangent points: in the cross-section the 2-d tangent
 * point from each end (T_xy = k x + s h perp(x) / |x|, depending on that
 * end alone); along the axis the rise shared in proportion to the planar
 * lengths, z1 = a_z + rise ta / planar, z2 = b_z - rise tb / planar. */
static int cylinder_tangent_jac(const double a[3], const double b[3], const wrap_arc *arc,
                                const double T[3], int which, double r, double Ja[9],
                                double Jb[9])
{
    const double *x = which ? b : a;
    const double ra2 = a[0] * a[0] + a[1] * a[1], rb2 = b[0] * b[0] + b[1] * b[1];
    const double ta = sqrt(fmax(0.0, ra2 - r * r)), tb = sqrt(fmax(0.0, rb2 - r * r));
    const double sigma = arc->sweep < 0.0 ? -1.0 : 1.0, turn = fabs(arc->sweep);
    const double planar = ta + r * turn + tb, rise = b[2] - a[2];
    if (!(ta > 0.0 && tb > 0.0 && planar > 0.0)) return -1;
    const double xx = x[0] * x[0] + x[1] * x[1], k = r * r / xx, h = r * sqrt(1.0 - k);
    const double nx = sqrt(xx), perp[2] = {-x[1] / nx, x[0] / nx};
    const double s = (T[0] - k * x[0]) * perp[0] + (T[1] - k * x[1]) * perp[1] < 0.0 ? -1.0 : 1.0;
    for (int col = 0; col < 6; ++col) {
        double da[3] = {0.0, 0.0, 0.0}, db[3] = {0.0, 0.0, 0.0};
        (col < 3 ? da : db)[col % 3] = 1.0;
        const double *dx = which ? db : da;
        /* cross-section */
        const double dxx = 2.0 * (x[0] * dx[0] + x[1] * dx[1]);
        const double dk = -r * r * dxx / (xx * xx);
        const double dh = r * (r * r * dxx / (xx * xx)) / (2.0 * sqrt(1.0 - k));
        const double xdx = (x[0] * dx[0] + x[1] * dx[1]) / (nx * nx * nx);
        const double dperp[2] = {-dx[1] / nx + x[1] * xdx, dx[0] / nx - x[0] * xdx};
        double *J = col < 3 ? Ja : Jb;
        for (int i = 0; i < 2; ++i)
            J[i + 3 * (col % 3)] = dk * x[i] + k * dx[i] + s * (dh * perp[i] + h * dperp[i]);
        /* along the axis */
        const double dra = a[0] * da[0] + a[1] * da[1], drb = b[0] * db[0] + b[1] * db[1];
        const double dta = dra / ta, dtb = drb / tb;
        const double dth_a = (a[0] * da[1] - a[1] * da[0]) / ra2;
        const double dth_b = (b[0] * db[1] - b[1] * db[0]) / rb2;
        const double dal_a = r * dra / (ra2 * ta), dal_b = r * drb / (rb2 * tb);
        const double dturn = sigma * (dth_b - dth_a) - dal_a - dal_b;
        const double dplanar = dta + r * dturn + dtb, drise = db[2] - da[2];
        J[2 + 3 * (col % 3)] =
            which ? db[2] - (drise * tb + rise * dtb) / planar + rise * tb * dplanar / (planar * planar)
                  : da[2] + (drise * ta + rise * dta) / planar - rise * ta * dplanar / (planar * planar);
    }
    return 0;
}

int wrap_tangent_jacobian(const tlbf_wrap_surface *s, const tlbf_pose *pose, const double ag[3],
                          const double bg[3], const wrap_arc *arc, int which, double Ja[9],
                          double Jb[9])
{
    double a[3], b[3], T[3], Sa[9], Sb[9];
    wrap_to_surface(pose, ag, a);
    wrap_to_surface(pose, bg, b);
    wrap_to_surface(pose, which ? arc->t2 : arc->t1, T);
    int rc = -1;
    if (s->type == TLBF_WRAP_SPHERE)
        rc = which ? sphere_tangent_jac(b, a, T, s->radius, Sb, Sa)
                   : sphere_tangent_jac(a, b, T, s->radius, Sa, Sb);
    else if (s->type == TLBF_WRAP_CYLINDER)
        rc = cylinder_tangent_jac(a, b, arc, T, which, s->radius, Sa, Sb);
    else if ((s->type == TLBF_WRAP_ELLIPSOID || s->type == TLBF_WRAP_TORUS) && arc->has_t_jac) {
        memcpy(Sa, arc->t_jac[2 * which], sizeof Sa);
        memcpy(Sb, arc->t_jac[2 * which + 1], sizeof Sb);
        rc = 0;
    }
    if (rc) return rc;
    /* ground: R S R^T */
    const double *R = pose->R;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double va = 0.0, vb = 0.0;
            for (int p = 0; p < 3; ++p)
                for (int q = 0; q < 3; ++q) {
                    va += R[i + 3 * p] * Sa[p + 3 * q] * R[j + 3 * q];
                    vb += R[i + 3 * p] * Sb[p + 3 * q] * R[j + 3 * q];
                }
            Ja[i + 3 * j] = va;
            Jb[i + 3 * j] = vb;
        }
    return 0;
}
