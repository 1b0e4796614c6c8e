/* bridge_paths_geometry.cpp - the geometry the CablePath engine decides with
 * (docs/paths.md, "The Simbody engine"): whether a straight piece of a path
 * touches a wrap surface, on which side, the contact-point hints CablePath
 * starts from, the exact wrap of a sphere and a cylinder that checks
 * CablePath's answer, and the tangent point of a line that recovers the
 * contact points from CablePath's unit-tension forces. All in the surface
 * frame S; hand-written because no packaged library wraps lines over these
 * surfaces. Calls nothing else of the bridge. */
#include "bridge_paths.hpp"

#include <cmath>

namespace tlbf_bridge
{

namespace
{

const double two_pi = 2.0 * Pi;

double wrap_angle(double a) /* into [0, 2 pi) */
{
    a = std::fmod(a, two_pi);
    return a < 0 ? a + two_pi : a;
}

/* A wrap of the 2-D circle |x| = r by the path p1 -> p2 (both outside),
 * travelling around the centre with sense sigma (+1 counter-clockwise):
 * the tangent angles and the arc between them (negative: the straight
 * line clears the circle on that side). */
struct CircleWrap {
    double t1, t2, arc; /* angles of the tangent points; arc angle (rad) */
    double h1, h2;      /* straight lengths p1 -> T1 and T2 -> p2 */
};

CircleWrap circle_wrap(double x1, double y1, double x2, double y2, double r, int sigma)
{
    const double d1 = std::hypot(x1, y1), d2 = std::hypot(x2, y2);
    const double a1 = std::acos(r / d1), a2 = std::acos(r / d2);
    const double th1 = std::atan2(y1, x1), th2 = std::atan2(y2, x2);
    CircleWrap w;
    w.t1 = th1 + sigma * a1;
    w.t2 = th2 - sigma * a2;
    w.arc = wrap_angle(sigma * (th2 - th1)) - a1 - a2;
    w.h1 = std::sqrt(d1 * d1 - r * r);
    w.h2 = std::sqrt(d2 * d2 - r * r);
    return w;
}

bool both_allowed(const PathSurface &g, const Vec3 &p1, const Vec3 &p2)
{
    if (g.quadrant_axis < 0) return true;
    if (g.type == TLBF_WRAP_CYLINDER && g.quadrant_axis == 2) return true;
    const int a = g.quadrant_axis;
    return g.quadrant_sign * p1[a] > 0 && g.quadrant_sign * p2[a] > 0;
}

/* The contact rule shared by circle-like wraps (sphere in the plane of its
 * centre and the two points, cylinder in projection, ellipsoid scaled to a
 * unit sphere), as the analytic engine has it (docs/paths.md): without a
 * quadrant, the shorter way round when the straight piece pierces the
 * circle; with one, the way round whose arc middle lies furthest on the
 * allowed side, taken when the piece pierces or, for a cylinder
 * (`forced`), also when the piece passes clear on the forbidden side with
 * an end there (OpenSim's WrapCylinder). Returns the sense chosen, 0 for
 * no contact. `mid_of(sense, wrap)` maps the arc's middle to S. */
template <class MidOf>
int choose_sense(const PathSurface &g, double x1, double y1, double x2, double y2, double r,
                 const Vec3 &p1, const Vec3 &p2, bool forced, MidOf mid_of, CircleWrap &out,
                 bool &pierces)
{
    const int natural = (x1 * y2 - y1 * x2) >= 0 ? 1 : -1;
    const CircleWrap wn = circle_wrap(x1, y1, x2, y2, r, natural);
    pierces = wn.arc > 0;
    out = wn;
    const bool constrained =
        g.quadrant_axis >= 0 && !(g.type == TLBF_WRAP_CYLINDER && g.quadrant_axis == 2);
    if (!constrained) return pierces ? natural : 0;
    const CircleWrap wf = circle_wrap(x1, y1, x2, y2, r, -natural);
    const int a = g.quadrant_axis;
    const double sn = g.quadrant_sign * mid_of(natural, wn)[a];
    const double sf = g.quadrant_sign * mid_of(-natural, wf)[a];
    if (sn >= sf) return pierces ? natural : 0;
    if (wf.arc > 0 && (pierces || (forced && !both_allowed(g, p1, p2)))) {
        out = wf;
        return -natural;
    }
    return 0;
}

/* Sphere of radius r at the origin of S (also the ellipsoid, scaled). */
bool sphere_contact(const PathSurface &g, const Vec3 &p1, const Vec3 &p2, double r, Vec3 &P,
                    Vec3 &Q, double &wrapped_length, double &turn, bool &pierces)
{
    const double d1 = p1.norm(), d2 = p2.norm();
    if (d1 <= r || d2 <= r) return false; /* OpenSim: a point inside, no wrap */
    const Vec3 e1 = p1 / d1;
    Vec3 n = cross(p1, p2);
    if (n.norm() < 1e-12 * d1 * d2) {
        /* the centre on the line: every plane through it is a geodesic
         * plane; take the one holding the allowed quadrant (else any) */
        Vec3 pick(0);
        if (g.quadrant_axis >= 0)
            pick[g.quadrant_axis] = g.quadrant_sign;
        else
            pick[std::fabs(e1[0]) < 0.9 ? 0 : 1] = 1;
        n = cross(e1, pick);
        if (n.norm() < 1e-12) n = cross(e1, Vec3(0, 0, 1));
    }
    n = n / n.norm();
    const Vec3 e2 = cross(n, e1);
    const double x2 = dot(p2, e1), y2 = dot(p2, e2);
    auto to_s = [&](double angle) { return r * (std::cos(angle) * e1 + std::sin(angle) * e2); };
    CircleWrap w;
    const int sense = choose_sense(
        g, d1, 0.0, x2, y2, r, p1, p2, false,
        [&](int s, const CircleWrap &cw) { return to_s(cw.t1 + s * 0.5 * cw.arc); }, w, pierces);
    if (!sense) return false;
    P = to_s(w.t1);
    Q = to_s(w.t2);
    wrapped_length = w.h1 + r * w.arc + w.h2;
    turn = w.arc;
    return true;
}

bool cylinder_contact(const PathSurface &g, const Vec3 &p1, const Vec3 &p2, Vec3 &P, Vec3 &Q,
                      double &wrapped_length, double &turn, bool &pierces)
{
    const double r = g.radius;
    if (std::hypot(p1[0], p1[1]) <= r || std::hypot(p2[0], p2[1]) <= r) return false;
    auto at = [&](double angle, double z) {
        return Vec3(r * std::cos(angle), r * std::sin(angle), z);
    };
    CircleWrap w;
    const int sense = choose_sense(
        g, p1[0], p1[1], p2[0], p2[1], r, p1, p2, true,
        [&](int s, const CircleWrap &cw) { return at(cw.t1 + s * 0.5 * cw.arc, 0.0); }, w, pierces);
    if (!sense) return false;
    /* the helix unrolls to a straight line: z grows with the unrolled length */
    const double H = w.h1 + r * w.arc + w.h2, dz = p2[2] - p1[2];
    P = at(w.t1, p1[2] + dz * w.h1 / H);
    Q = at(w.t2, p1[2] + dz * (w.h1 + r * w.arc) / H);
    if (g.length > 0) { /* OpenSim: no wrap when both contacts lie beyond the ends */
        const double half = 0.5 * g.length;
        if (std::fabs(P[2]) > half && std::fabs(Q[2]) > half) return false;
    }
    wrapped_length = std::sqrt(H * H + dz * dz);
    turn = w.arc;
    return true;
}

/* Squared distance of x from the torus's centre circle (radius R in z = 0). */
double circle_distance2(const PathSurface &g, const Vec3 &x)
{
    const double rho = std::hypot(x[0], x[1]) - g.torus_radius;
    return rho * rho + x[2] * x[2];
}

/* Minimise f over [lo, hi] by sampling, then golden sections (f smooth). */
template <class F> double minimise_1d(F f, double lo, double hi)
{
    const int n = 48;
    int best = 0;
    double fbest = f(lo);
    for (int i = 1; i <= n; ++i) {
        const double v = f(lo + (hi - lo) * i / n);
        if (v < fbest) fbest = v, best = i;
    }
    double a = lo + (hi - lo) * std::max(best - 1, 0) / n;
    double b = lo + (hi - lo) * std::min(best + 1, n) / n;
    const double k = 0.5 * (std::sqrt(5.0) - 1.0);
    double c = b - k * (b - a), d = a + k * (b - a), fc = f(c), fd = f(d);
    for (int it = 0; it < 80 && b - a > 1e-14 * (1 + std::fabs(a)); ++it) {
        if (fc < fd) {
            b = d, d = c, fd = fc, c = b - k * (b - a), fc = f(c);
        } else {
            a = c, c = d, fc = fd, d = a + k * (b - a), fd = f(d);
        }
    }
    return 0.5 * (a + b);
}

/* Torus: contact when the straight piece enters the solid tube; the hint is
 * the wrap of a cylinder of the tube's radius laid along the centre circle
 * at its point nearest the piece (as OpenSim's WrapTorus places one). */
bool torus_contact(const PathSurface &g, const Vec3 &p1, const Vec3 &p2, Vec3 &P, Vec3 &Q,
                   double &wrapped_length, double &turn, bool &pierces)
{
    const double a = g.tube_radius;
    if (circle_distance2(g, p1) <= a * a || circle_distance2(g, p2) <= a * a) return false;
    const Vec3 d = p2 - p1;
    const double t = minimise_1d([&](double s) { return circle_distance2(g, p1 + s * d); }, 0, 1);
    const Vec3 x = p1 + t * d;
    if (circle_distance2(g, x) >= a * a) return false;
    double rho = std::hypot(x[0], x[1]);
    const Vec3 radial = rho > 1e-12 ? Vec3(x[0] / rho, x[1] / rho, 0) : Vec3(1, 0, 0);
    /* local cylinder frame: origin on the circle, z along the circle's tangent */
    const Vec3 o = g.torus_radius * radial, ez(-radial[1], radial[0], 0), ex = radial,
               ey = cross(ez, ex);
    auto local = [&](const Vec3 &v) {
        return Vec3(dot(v - o, ex), dot(v - o, ey), dot(v - o, ez));
    };
    PathSurface cyl = g;
    cyl.type = TLBF_WRAP_CYLINDER;
    cyl.radius = a;
    cyl.length = 0;
    cyl.quadrant_axis = -1;
    Vec3 Pl, Ql;
    if (!cylinder_contact(cyl, local(p1), local(p2), Pl, Ql, wrapped_length, turn, pierces))
        return false;
    P = o + Pl[0] * ex + Pl[1] * ey + Pl[2] * ez;
    Q = o + Ql[0] * ex + Ql[1] * ey + Ql[2] * ez;
    return true;
}

} // namespace

bool path_surface_contact(const PathSurface &g, const Vec3 &p1, const Vec3 &p2, Vec3 &P, Vec3 &Q,
                          double &wrapped_length, double &turn, bool &pierces)
{
    switch (g.type) {
    case TLBF_WRAP_SPHERE:
        return sphere_contact(g, p1, p2, g.radius, P, Q, wrapped_length, turn, pierces);
    case TLBF_WRAP_CYLINDER:
        return cylinder_contact(g, p1, p2, P, Q, wrapped_length, turn, pierces);
    case TLBF_WRAP_ELLIPSOID: {
        /* scaled to the unit sphere: contact and side are exact there, the
         * points mapped back are hints (the length only ranks candidates) */
        const Vec3 s1(p1[0] / g.radii[0], p1[1] / g.radii[1], p1[2] / g.radii[2]);
        const Vec3 s2(p2[0] / g.radii[0], p2[1] / g.radii[1], p2[2] / g.radii[2]);
        Vec3 Ps, Qs;
        double unused;
        if (!sphere_contact(g, s1, s2, 1.0, Ps, Qs, unused, turn, pierces)) return false;
        for (int i = 0; i < 3; ++i)
            P[i] = Ps[i] * g.radii[i], Q[i] = Qs[i] * g.radii[i];
        wrapped_length = (P - p1).norm() + (Q - P).norm() + (p2 - Q).norm();
        return true;
    }
    case TLBF_WRAP_TORUS: return torus_contact(g, p1, p2, P, Q, wrapped_length, turn, pierces);
    }
    return false;
}

double path_surface_tangent(const PathSurface &g, const Vec3 &x0, const Vec3 &e, const Vec3 &near,
                            Vec3 &P)
{
    switch (g.type) {
    case TLBF_WRAP_SPHERE: {
        P = x0 - dot(x0, e) * e;
        return P.norm() - g.radius;
    }
    case TLBF_WRAP_CYLINDER: {
        const double exy2 = e[0] * e[0] + e[1] * e[1];
        const double t = exy2 > 1e-24 ? -(x0[0] * e[0] + x0[1] * e[1]) / exy2 : dot(near - x0, e);
        P = x0 + t * e;
        return std::hypot(P[0], P[1]) - g.radius;
    }
    case TLBF_WRAP_ELLIPSOID: {
        const Vec3 xs(x0[0] / g.radii[0], x0[1] / g.radii[1], x0[2] / g.radii[2]);
        const Vec3 es(e[0] / g.radii[0], e[1] / g.radii[1], e[2] / g.radii[2]);
        const double t = -dot(xs, es) / dot(es, es);
        P = x0 + t * e;
        const Vec3 ps(P[0] / g.radii[0], P[1] / g.radii[1], P[2] / g.radii[2]);
        return (ps.norm() - 1.0) * std::min(g.radii[0], std::min(g.radii[1], g.radii[2]));
    }
    case TLBF_WRAP_TORUS: {
        const double tn = dot(near - x0, e), w = g.tube_radius + g.torus_radius;
        const double t =
            minimise_1d([&](double s) { return circle_distance2(g, x0 + s * e); }, tn - w, tn + w);
        P = x0 + t * e;
        return std::sqrt(circle_distance2(g, P)) - g.tube_radius;
    }
    }
    P = x0;
    return 0;
}

Vec3 path_surface_normal(const PathSurface &g, const Vec3 &x)
{
    Vec3 n;
    switch (g.type) {
    case TLBF_WRAP_SPHERE: n = x; break;
    case TLBF_WRAP_CYLINDER: n = Vec3(x[0], x[1], 0); break;
    case TLBF_WRAP_ELLIPSOID:
        n = Vec3(x[0] / (g.radii[0] * g.radii[0]), x[1] / (g.radii[1] * g.radii[1]),
                 x[2] / (g.radii[2] * g.radii[2]));
        break;
    case TLBF_WRAP_TORUS: {
        const double rho = std::hypot(x[0], x[1]);
        const Vec3 c = rho > 1e-12 ? Vec3(x[0], x[1], 0) * (g.torus_radius / rho) : Vec3(0);
        n = x - c;
        break;
    }
    }
    const double len = n.norm();
    return len > 0 ? n / len : n;
}

} // namespace tlbf_bridge
