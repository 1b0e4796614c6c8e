/* wrap_torus.c - one straight path segment against a torus, as OpenSim's
 * WrapTorus: find the point of the ring (radius outer_radius, in the
 * surface's z = 0 plane) closest to the segment's line, searching from each
 * end (a quadrant keeps only an allowed-side point); put there a cylinder
 * of the tube's radius (inner_radius) along the ring's tangent, with the
 * quadrant that makes the path pass on the hole's side, and wrap over it.
 * tlbf finds the ring point exactly (OpenSim: to 1e-4) and the cylinder
 * wrap is tlbf's exact helix; the cylinder moves with the segment, so the
 * unit-tension forces are not exact gradients (docs/paths.md).
 *
 * Hand-written: no packaged library does OpenSim-style wrapping. */
#include "wrap_internal.h"

#include <math.h>
#include <string.h>

#define CYLINDER_LENGTH 10000.0 /* OpenSim's CYL_LENGTH: in effect infinite */

/* The stationary point of the squared distance from x(u) = p + u n to the
 * ring, d2(u) = |x|^2 + R^2 - 2 R |x_xy|, nearest u = 0 (OpenSim's
 * least-squares search starts there): safeguarded Newton. */
static int ring_closest(double ring, const double p[3], const double n[3], double x[3],
                        double *distance)
{
    double u = 0.0;
    for (int it = 0; it < 100; ++it) {
        for (int i = 0; i < 3; ++i)
            x[i] = p[i] + u * n[i];
        const double rho = hypot(x[0], x[1]);
        if (!(rho > 0.0)) return -1;
        const double s = x[0] * n[0] + x[1] * n[1], nn = n[0] * n[0] + n[1] * n[1];
        const double g = 2.0 * (x[0] * n[0] + x[1] * n[1] + x[2] * n[2]) - 2.0 * ring * s / rho;
        const double h = 2.0 - 2.0 * ring * (nn / rho - s * s / (rho * rho * rho));
        double du = h > 0.0 ? -g / h : -0.5 * g;
        const double cap = ring + sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
        du = fmax(-cap, fmin(cap, du));
        u += du;
        if (fabs(du) <= 1e-15 * (1.0 + fabs(u)) + 1e-300) {
            for (int i = 0; i < 3; ++i)
                x[i] = p[i] + u * n[i];
            const double r = hypot(x[0], x[1]);
            *distance = sqrt(
                fmax(0.0, x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + ring * ring - 2.0 * ring * r));
            return r > 0.0 ? 0 : -1;
        }
    }
    return -1;
}

/* OpenSim's choice between the two searches' points; 0 = no wrap. */
static int ring_choose(const tlbf_wrap_surface *s, const double x1[3], double d1,
                       const double x2[3], double d2, const double **pick)
{
    const int k = s->quadrant_axis;
    if (k >= 0) {
        const int ok1 = (x1[k] < 0.0 ? -1 : 1) == s->quadrant_sign;
        const int ok2 = (x2[k] < 0.0 ? -1 : 1) == s->quadrant_sign;
        if (!ok1 && !ok2) return 0;
        if (ok1 != ok2) {
            *pick = ok1 ? x1 : x2;
            return 1;
        }
    }
    *pick = d1 < d2 ? x1 : x2;
    return 1;
}

/* How the ring point's angle phi moves with the segment's ends (surface
 * frame): x is the stationary point of the squared distance to the ring on
 * the line a + t n, g(x, n) = 0; differentiating g gives dt, and
 * phi = atan2(x_y, x_x). */
static void ring_angle_gradient(double ring, const double a[3], const double b[3],
                                const double x[3], double dphi_da[3], double dphi_db[3])
{
    double n[3], len = 0.0;
    for (int i = 0; i < 3; ++i) {
        n[i] = b[i] - a[i];
        len += n[i] * n[i];
    }
    len = sqrt(len);
    for (int i = 0; i < 3; ++i)
        n[i] /= len;
    const double rho = hypot(x[0], x[1]), s = x[0] * n[0] + x[1] * n[1];
    const double t = (x[0] - a[0]) * n[0] + (x[1] - a[1]) * n[1] + (x[2] - a[2]) * n[2];
    double gx[3], gn[3];
    for (int i = 0; i < 3; ++i) {
        const double xy = i < 2 ? x[i] : 0.0, nxy = i < 2 ? n[i] : 0.0;
        gx[i] = 2.0 * n[i] - 2.0 * ring * (nxy / rho - s * xy / (rho * rho * rho));
        gn[i] = 2.0 * x[i] - 2.0 * ring * xy / rho;
    }
    const double h = gx[0] * n[0] + gx[1] * n[1] + gx[2] * n[2];
    const double q[3] = {-x[1] / (rho * rho), x[0] / (rho * rho), 0.0};
    const double qn = q[0] * n[0] + q[1] * n[1];
    double k[3], m[3];
    for (int i = 0; i < 3; ++i) {
        k[i] = q[i] - qn / h * gx[i];
        m[i] = t * q[i] - qn / h * (t * gx[i] + gn[i]);
    }
    const double mn = m[0] * n[0] + m[1] * n[1] + m[2] * n[2];
    for (int i = 0; i < 3; ++i) {
        const double pm = (m[i] - mn * n[i]) / len; /* (I - n n^T) m / len */
        dphi_da[i] = k[i] - pm;
        dphi_db[i] = pm;
    }
}

wrap_status wrap_line_torus(const tlbf_wrap_surface *s, const tlbf_pose *pose, const double ag[3],
                            const double bg[3], wrap_arc *arc)
{
    double a[3], b[3], n[3], x1[3], x2[3], d1, d2;
    wrap_to_surface(pose, ag, a);
    wrap_to_surface(pose, bg, b);
    const double len = sqrt((b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1]) +
                            (b[2] - a[2]) * (b[2] - a[2]));
    if (!(len > 0.0)) return WRAP_NONE;
    for (int i = 0; i < 3; ++i)
        n[i] = (b[i] - a[i]) / len;
    if (ring_closest(s->outer_radius, a, n, x1, &d1)) return WRAP_FAILED;
    const double back[3] = {-n[0], -n[1], -n[2]};
    if (ring_closest(s->outer_radius, b, back, x2, &d2)) return WRAP_FAILED;
    const double *x;
    if (!ring_choose(s, x1, d1, x2, d2, &x)) return WRAP_NONE;
    /* the cylinder frame C in S: X towards the torus axis, Y = -z, Z = X x Y
     * (the ring's tangent), origin on the ring */
    const double rho = hypot(x[0], x[1]);
    const double X[3] = {-x[0] / rho, -x[1] / rho, 0.0}, Y[3] = {0.0, 0.0, -1.0};
    const double Z[3] = {X[1] * Y[2] - X[2] * Y[1], X[2] * Y[0] - X[0] * Y[2], 0.0};
    const double origin[3] = {-s->outer_radius * X[0], -s->outer_radius * X[1], 0.0};
    const double C[9] = {X[0], X[1], X[2], Y[0], Y[1], Y[2], Z[0], Z[1], Z[2]};
    tlbf_pose cyl_pose;
    for (int i = 0; i < 3; ++i) {
        cyl_pose.p[i] = pose->p[i];
        for (int j = 0; j < 3; ++j) {
            double r = 0.0;
            for (int k = 0; k < 3; ++k)
                r += pose->R[i + 3 * k] * C[k + 3 * j];
            cyl_pose.R[i + 3 * j] = r;
            cyl_pose.p[i] += pose->R[i + 3 * j] * origin[j];
        }
    }
    tlbf_wrap_surface cyl = *s;
    cyl.type = TLBF_WRAP_CYLINDER;
    cyl.radius = s->inner_radius;
    cyl.length = CYLINDER_LENGTH;
    cyl.quadrant_axis = 0;
    cyl.quadrant_sign = 1;
    const wrap_status status = wrap_line_cylinder(&cyl, &cyl_pose, ag, bg, arc);
    if (status != WRAP_WRAPPED && status != WRAP_MANDATORY)
        return WRAP_NONE; /* OpenSim: no wrap points, so no wrap */
    /* the arc from the cylinder's frame to the torus's */
    double e1[3], e2[3], e3[3];
    for (int i = 0; i < 3; ++i) {
        e1[i] = C[i] * arc->e1[0] + C[i + 3] * arc->e1[1] + C[i + 6] * arc->e1[2];
        e2[i] = C[i] * arc->e2[0] + C[i + 3] * arc->e2[1] + C[i + 6] * arc->e2[2];
        e3[i] = C[i] * arc->e3[0] + C[i + 3] * arc->e3[1] + C[i + 6] * arc->e3[2];
    }
    memcpy(arc->e1, e1, sizeof e1);
    memcpy(arc->e2, e2, sizeof e2);
    memcpy(arc->e3, e3, sizeof e3);
    memcpy(arc->o, origin, sizeof origin);
    /* The cylinder turns about the torus axis with phi: dl/dphi = -M_z, the
     * pulls' moment about that axis (the cylinder wrap itself is shortest). */
    double t1[3], t2[3], dphi_da[3], dphi_db[3];
    wrap_to_surface(pose, arc->t1, t1);
    wrap_to_surface(pose, arc->t2, t2);
    double p1[3] = {a[0] - t1[0], a[1] - t1[1], a[2] - t1[2]};
    double p2[3] = {b[0] - t2[0], b[1] - t2[1], b[2] - t2[2]};
    const double n1 = sqrt(p1[0] * p1[0] + p1[1] * p1[1] + p1[2] * p1[2]);
    const double n2 = sqrt(p2[0] * p2[0] + p2[1] * p2[1] + p2[2] * p2[2]);
    double mz = 0.0;
    if (n1 > 0.0) mz += (t1[0] * p1[1] - t1[1] * p1[0]) / n1;
    if (n2 > 0.0) mz += (t2[0] * p2[1] - t2[1] * p2[0]) / n2;
    ring_angle_gradient(s->outer_radius, a, b, x, dphi_da, dphi_db);
    for (int i = 0; i < 3; ++i) {
        double ga = 0.0, gb = 0.0;
        for (int j = 0; j < 3; ++j) {
            ga += pose->R[i + 3 * j] * dphi_da[j];
            gb += pose->R[i + 3 * j] * dphi_db[j];
        }
        arc->grad_a[i] = -mz * ga;
        arc->grad_b[i] = -mz * gb;
    }
    return WRAP_WRAPPED; /* OpenSim's torus never wraps mandatorily */
}
