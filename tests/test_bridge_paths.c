/* test_bridge_paths.c - Simbody's CablePath as a path engine
 * (tlbf_sb_paths_*, simbody_bridge/bridge_paths.cpp; docs/paths.md).
 *
 * References: closed forms (straight paths, the planar wrap of a circle,
 * the great-circle wrap of a sphere, the tangency angle where a path over a
 * cylinder lifts off), central finite differences of the length (the
 * unit-tension forces are -dl/dx), the balance of a massless cable (its
 * forces and moments sum to zero), and the engine itself evaluated fresh
 * (sweeps in any order give the same numbers). */
#include "tlbf_test_util.h"
#include "tlbf_muscle.h"
#include "tlbf_simbody.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#define MAX_POINTS 8

static const double pi = 3.14159265358979323846;
/* CablePath's forces over a torus match -dl/dx to 5e-5 only (its geodesics
 * are integrated numerically, docs/paths.md) */
#define TORUS_FD_TOL 2e-4
#define MAX_WRAPS 3

typedef struct {
    double length;
    double point_force[3 * MAX_POINTS];
    double wrap_force[6 * MAX_WRAPS];
    int wrap_contact[MAX_WRAPS];
    double polyline[3 * 32];
    int n_polyline;
} result;

static const tlbf_pose identity_pose = {{1, 0, 0, 0, 1, 0, 0, 0, 1}, {0, 0, 0}};

static tlbf_wrap_surface sphere(const char *name, double r)
{
    tlbf_wrap_surface s;
    memset(&s, 0, sizeof s);
    s.name = name;
    s.type = TLBF_WRAP_SPHERE;
    s.radius = r;
    s.quadrant_axis = -1;
    s.quadrant_sign = 1;
    return s;
}

static tlbf_wrap_surface cylinder(const char *name, double r, int axis, int sign)
{
    tlbf_wrap_surface s = sphere(name, r);
    s.type = TLBF_WRAP_CYLINDER;
    s.length = 0; /* unbounded */
    s.quadrant_axis = axis;
    s.quadrant_sign = sign;
    return s;
}

static tlbf_sb_paths *make_paths(int n_surfaces, const tlbf_wrap_surface *s, int n_points,
                                 int n_wraps, const tlbf_path_wrap *wraps)
{
    tlbf_path_layout layout = {"muscle", n_points, n_wraps, wraps};
    tlbf_sb_paths *p = NULL;
    tlbf_error err = {0, ""};
    const int rc = tlbf_sb_paths_create(n_surfaces, s, 1, &layout, &p, &err);
    if (rc) print_error("%s\n", err.message);
    assert_int_equal(rc, 0);
    return p;
}

static int solve(tlbf_sb_paths *p, int n_active, const int *active, const double *points,
                 const tlbf_pose *poses, result *r, tlbf_error *err)
{
    tlbf_path_input in = {n_active, active, points, poses};
    tlbf_path_solution out = {0, r->point_force, r->wrap_force, r->wrap_contact, r->polyline, 32,
                              0};
    memset(r, 0, sizeof *r);
    const int rc = tlbf_sb_paths_solve(p, 0, &in, &out, err);
    r->length = out.length;
    r->n_polyline = out.n_polyline;
    return rc;
}

static void solve_ok(tlbf_sb_paths *p, int n_active, const int *active, const double *points,
                     const tlbf_pose *poses, result *r)
{
    tlbf_error err = {0, ""};
    const int rc = solve(p, n_active, active, points, poses, r, &err);
    if (rc) print_error("%s\n", err.message);
    assert_int_equal(rc, 0);
}

static double dist3(const double *a, const double *b)
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                (a[2] - b[2]) * (a[2] - b[2]));
}

/* ------------------------------------------------------- via points only */

static void test_via_points_closed_form(void **state)
{
    (void)state;
    tlbf_sb_paths *p = make_paths(0, NULL, 5, 0, NULL);
    /* listed point 2 is inactive (a conditional point out of range) */
    const int active[4] = {0, 1, 3, 4};
    const double x[12] = {0, 0, 0, 0.1, 0.02, 0, 0.15, 0.1, 0.03, 0.3, 0.05, -0.02};
    result r;
    solve_ok(p, 4, active, x, NULL, &r);
    double expected = 0;
    for (int k = 0; k < 3; ++k)
        expected += dist3(x + 3 * k, x + 3 * k + 3);
    assert_near(r.length, expected, 1e-15);
    /* each point is pulled towards its neighbours along the unit directions */
    for (int k = 0; k < 4; ++k)
        for (int i = 0; i < 3; ++i) {
            double f = 0;
            if (k > 0) f += (x[3 * (k - 1) + i] - x[3 * k + i]) / dist3(x + 3 * k, x + 3 * k - 3);
            if (k < 3) f += (x[3 * (k + 1) + i] - x[3 * k + i]) / dist3(x + 3 * k, x + 3 * k + 3);
            assert_near(r.point_force[3 * k + i], f, 1e-15);
        }
    assert_int_equal(r.n_polyline, 4);
    tlbf_sb_paths_free(p);
}

/* -------------------------------------------- cylinder on the joint axis */

/* B on a body turning by theta about z; A fixed; both at radius ra from the
 * axis, in the plane z = 0. The line AB passes at ra cos(theta/2) from the
 * axis, so a cylinder of radius r is touched for theta > 2 acos(r/ra). */
static const double ra = 0.1, rcyl = 0.05;

static void arm_points(double theta, double *x)
{
    x[0] = ra, x[1] = 0, x[2] = 0;
    x[3] = ra * cos(theta), x[4] = ra * sin(theta), x[5] = 0;
}

/* -dl/dtheta from the force on B: f_B . (z x B) */
static double arm_moment(const result *r, const double *x)
{
    return r->point_force[3] * -x[4] + r->point_force[4] * x[3];
}

static void test_cylinder_moment_arm_and_lift_off(void **state)
{
    (void)state;
    const tlbf_wrap_surface s = cylinder("knee", rcyl, -1, 1);
    const tlbf_path_wrap w = {0, -1, -1};
    tlbf_sb_paths *p = make_paths(1, &s, 2, 1, &w);
    const int active[2] = {0, 1};
    const double theta_lift = 2 * acos(rcyl / ra);
    int switches = 0, last_contact = -1;
    double last_length = 0;
    const int n = 200;
    for (int k = 0; k <= n; ++k) {
        const double theta = 1.2 + (2.9 - 1.2) * k / n;
        double x[6];
        arm_points(theta, x);
        result r;
        solve_ok(p, 2, active, x, &identity_pose, &r);
        const double chord = dist3(x, x + 3);
        if (theta > theta_lift) {
            assert_int_equal(r.wrap_contact[0], 1);
            const double wrapped = 2 * sqrt(ra * ra - rcyl * rcyl) + rcyl * (theta - theta_lift);
            /* CablePath integrates its geodesics numerically (docs/paths.md) */
            assert_near(r.length, wrapped, 5e-7);
            assert_near(arm_moment(&r, x), -rcyl, 1e-6);
        } else {
            assert_int_equal(r.wrap_contact[0], 0);
            assert_near(r.length, chord, 1e-15);
            /* the straight line's moment arm: its distance from the axis */
            assert_near(arm_moment(&r, x), -ra * cos(theta / 2), 1e-12);
        }
        if (last_contact >= 0) {
            if (r.wrap_contact[0] != last_contact) ++switches;
            /* continuous: a step changes the length by at most |ma| dtheta */
            assert_below(fabs(r.length - last_length), ra * (2.9 - 1.2) / n);
        }
        last_contact = r.wrap_contact[0];
        last_length = r.length;
    }
    assert_int_equal(switches, 1);
    tlbf_sb_paths_free(p);
}

/* ------------------------------------------------- sphere, great circle */

static void rotation_xyz(double a, double b, double c, double *R)
{
    /* R = Rx(a) Ry(b) Rz(c), column-major */
    const double ca = cos(a), sa = sin(a), cb = cos(b), sb = sin(b), cc = cos(c), sc = sin(c);
    const double M[3][3] = {{cb * cc, -cb * sc, sb},
                            {ca * sc + sa * sb * cc, ca * cc - sa * sb * sc, -sa * cb},
                            {sa * sc - ca * sb * cc, sa * cc + ca * sb * sc, ca * cb}};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            R[i + 3 * j] = M[i][j];
}

static void test_sphere_great_circle(void **state)
{
    (void)state;
    const double r = 0.03;
    const tlbf_wrap_surface s = sphere("head", r);
    const tlbf_path_wrap w = {0, -1, -1};
    tlbf_sb_paths *p = make_paths(1, &s, 2, 1, &w);
    tlbf_pose pose;
    rotation_xyz(0.3, -0.7, 1.1, pose.R);
    pose.p[0] = 0.01, pose.p[1] = -0.02, pose.p[2] = 0.05;
    const int active[2] = {0, 1};
    /* the two points at 0.07 and 0.09 m from the centre, 150 degrees apart */
    const double dA = 0.07, dB = 0.09, gamma = 150 * pi / 180;
    const double u[3] = {0.6, 0.0, 0.8}, v[3] = {0.0, 1.0, 0.0}; /* orthonormal plane */
    double x[6];
    for (int i = 0; i < 3; ++i) {
        x[i] = pose.p[i] + dA * u[i];
        x[3 + i] = pose.p[i] + dB * (cos(gamma) * u[i] + sin(gamma) * v[i]);
    }
    result res;
    solve_ok(p, 2, active, x, &pose, &res);
    const double expected =
        sqrt(dA * dA - r * r) + sqrt(dB * dB - r * r) + r * (gamma - acos(r / dA) - acos(r / dB));
    assert_int_equal(res.wrap_contact[0], 1);
    assert_near(res.length, expected, 1e-7);
    /* a massless cable is in balance: forces and moments about the centre sum to zero */
    for (int i = 0; i < 3; ++i)
        assert_near(res.point_force[i] + res.point_force[3 + i] + res.wrap_force[3 + i], 0, 1e-12);
    double m[3] = {res.wrap_force[0], res.wrap_force[1], res.wrap_force[2]};
    for (int k = 0; k < 2; ++k) {
        const double *f = res.point_force + 3 * k;
        const double d[3] = {x[3 * k] - pose.p[0], x[3 * k + 1] - pose.p[1],
                             x[3 * k + 2] - pose.p[2]};
        m[0] += d[1] * f[2] - d[2] * f[1];
        m[1] += d[2] * f[0] - d[0] * f[2];
        m[2] += d[0] * f[1] - d[1] * f[0];
    }
    for (int i = 0; i < 3; ++i)
        assert_near(m[i], 0, 1e-12);
    /* the contact points drawn lie on the sphere */
    assert_int_equal(res.n_polyline, 4);
    for (int k = 1; k <= 2; ++k)
        assert_near(dist3(res.polyline + 3 * k, pose.p), r, 1e-9);
    tlbf_sb_paths_free(p);
}

/* --------------------------------------------- forces = -dl/dx (FD 1e-6) */

static double length_at(tlbf_sb_paths *p, int n, const int *active, const double *x,
                        const tlbf_pose *poses)
{
    result r;
    solve_ok(p, n, active, x, poses, &r);
    return r.length;
}

static void check_fd(tlbf_sb_paths *p, int n, const int *active, double *x, tlbf_pose *poses,
                     int n_wraps, const double *point_tol, double wrap_tol)
{
    result r;
    solve_ok(p, n, active, x, poses, &r);
    const double h = 1e-5;
    double worst[MAX_POINTS] = {0};
    for (int k = 0; k < 3 * n; ++k) {
        const double keep = x[k];
        x[k] = keep + h;
        const double lp = length_at(p, n, active, x, poses);
        x[k] = keep - h;
        const double lm = length_at(p, n, active, x, poses);
        x[k] = keep;
        worst[k / 3] = fmax(worst[k / 3], fabs(-(lp - lm) / (2 * h) - r.point_force[k]));
        assert_near(-(lp - lm) / (2 * h), r.point_force[k], point_tol[k / 3]);
    }
    for (int k = 0; k < n; ++k)
        print_message("point %d: |F + dl/dx| = %.2e\n", k, worst[k]);
    for (int w = 0; w < n_wraps; ++w)
        for (int i = 0; i < 3; ++i) { /* moving the surface by dp changes l by -F . dp */
            const double keep = poses[w].p[i];
            poses[w].p[i] = keep + h;
            const double lp = length_at(p, n, active, x, poses);
            poses[w].p[i] = keep - h;
            const double lm = length_at(p, n, active, x, poses);
            poses[w].p[i] = keep;
            assert_near(-(lp - lm) / (2 * h), r.wrap_force[6 * w + 3 + i], wrap_tol);
        }
}

static void test_forces_are_length_gradient(void **state)
{
    (void)state;
    tlbf_wrap_surface s[3] = {sphere("ball", 0.03), cylinder("roll", 0.02, 0, 1),
                              sphere("egg", 0.025)};
    s[2].type = TLBF_WRAP_ELLIPSOID;
    s[2].radii[0] = 0.03, s[2].radii[1] = 0.02, s[2].radii[2] = 0.025;
    const int active[4] = {0, 1, 2, 3};
    /* a four-point path: the sphere on the first piece, the cylinder on the
     * second, the ellipsoid on the third */
    const tlbf_path_wrap w[3] = {{0, 0, 1}, {1, 1, 2}, {2, 2, 3}};
    tlbf_sb_paths *p = make_paths(3, s, 4, 3, w);
    tlbf_pose poses[3];
    rotation_xyz(0.2, 0.1, -0.4, poses[0].R);
    rotation_xyz(-0.3, 0.5, 0.2, poses[1].R);
    rotation_xyz(0.7, -0.2, 0.3, poses[2].R);
    const double c[3][3] = {{0.0, 0.1, 0.0}, {0.1, 0.2, 0.01}, {0.2, 0.1, -0.01}};
    memcpy(poses[0].p, c[0], sizeof c[0]);
    memcpy(poses[1].p, c[1], sizeof c[1]);
    memcpy(poses[2].p, c[2], sizeof c[2]);
    double x[12] = {-0.05, 0.08, 0.01, 0.06, 0.14, -0.005, 0.13, 0.24, 0.02, 0.25, 0.07, 0.0};
    result r;
    solve_ok(p, 4, active, x, poses, &r);
    assert_int_equal(r.wrap_contact[0], 1);
    assert_int_equal(r.wrap_contact[1], 1);
    assert_int_equal(r.wrap_contact[2], 1);
    /* CablePath integrates its geodesics numerically: its unit forces match
     * -dl/dx to 7e-8 over the sphere, 2.5e-7 over the cylinder (lengths
     * there in closed form between its contact points) and only 1.3e-4 over
     * the ellipsoid (points 2 and 3; docs/paths.md) */
    const double point_tol[4] = {2e-7, 1e-6, 5e-4, 5e-4};
    check_fd(p, 4, active, x, poses, 3, point_tol, 5e-4);
    tlbf_sb_paths_free(p);
}

/* ------------------------------------------------ history independence */

static void test_sweep_order_does_not_matter(void **state)
{
    (void)state;
    const tlbf_wrap_surface s = cylinder("elbow", rcyl, 1, 1);
    const tlbf_path_wrap w = {0, -1, -1};
    tlbf_sb_paths *p = make_paths(1, &s, 2, 1, &w);
    const int active[2] = {0, 1};
    enum { n = 41 };
    double fwd[n], bwd[n], rnd[n];
    int order[n];
    for (int k = 0; k < n; ++k)
        order[k] = k;
    srand(7);
    for (int k = n - 1; k > 0; --k) {
        const int j = rand() % (k + 1), t = order[k];
        order[k] = order[j], order[j] = t;
    }
    for (int pass = 0; pass < 3; ++pass)
        for (int i = 0; i < n; ++i) {
            const int k = pass == 0 ? i : (pass == 1 ? n - 1 - i : order[i]);
            double x[6];
            arm_points(0.5 + 4.0 * k / (n - 1), x);
            x[5] = 0.02; /* off the plane: a helix */
            result r;
            solve_ok(p, 2, active, x, &identity_pose, &r);
            (pass == 0 ? fwd : pass == 1 ? bwd : rnd)[k] = r.length;
        }
    for (int k = 0; k < n; ++k) {
        assert_near(bwd[k], fwd[k], 1e-12);
        assert_near(rnd[k], fwd[k], 1e-12);
    }
    tlbf_sb_paths_free(p);
}

static void test_large_jump_keeps_side(void **state)
{
    (void)state;
    /* a quadrant +y cylinder: the path must go round y > 0 whatever came before */
    const tlbf_wrap_surface s = cylinder("pulley", rcyl, 1, 1);
    const tlbf_path_wrap w = {0, -1, -1};
    tlbf_sb_paths *p = make_paths(1, &s, 2, 1, &w);
    const int active[2] = {0, 1};
    const double x0[6] = {-0.1, 0.01, 0, 0.1, 0.02, 0};
    const double jumps[4] = {0.1, -0.6, 1.2, 0.1};
    result first, r;
    solve_ok(p, 2, active, x0, &identity_pose, &first);
    assert_int_equal(first.wrap_contact[0], 1);
    for (int j = 0; j < 4; ++j) {
        double x[6];
        memcpy(x, x0, sizeof x);
        x[3] = 0.1 * cos(jumps[j]), x[4] = 0.1 * sin(jumps[j]);
        solve_ok(p, 2, active, x, &identity_pose, &r);
        if (r.wrap_contact[0])
            for (int k = 1; k <= 2; ++k)
                assert_below(-r.polyline[3 * k + 1], 0.0); /* contact points on y > 0 */
    }
    solve_ok(p, 2, active, x0, &identity_pose, &r);
    assert_near(r.length, first.length, 1e-12);
    /* both endpoints below the axis and the line through the cylinder: the
     * long way round y > 0, as OpenSim forces a constrained wrap */
    const double x1[6] = {-0.1, -0.01, 0, 0.1, -0.01, 0};
    solve_ok(p, 2, active, x1, &identity_pose, &r);
    assert_int_equal(r.wrap_contact[0], 1);
    const double a = acos(rcyl / dist3(x1, (double[3]){0, 0, 0}));
    const double between = pi + 2 * atan2(0.01, 0.1); /* from A to B through +y */
    const double expected =
        2 * sqrt(0.1 * 0.1 + 0.01 * 0.01 - rcyl * rcyl) + rcyl * (between - 2 * a);
    assert_near(r.length, expected, 5e-7);
    /* forced round the far side by 169 degrees: beyond what CablePath holds
     * from a fresh start, walked there by the bridge; the closed form */
    double x2[6];
    memcpy(x2, x0, sizeof x2);
    x2[3] = 0.1 * cos(-2.0), x2[4] = 0.1 * sin(-2.0);
    solve_ok(p, 2, active, x2, &identity_pose, &r);
    assert_int_equal(r.wrap_contact[0], 1);
    const double rA = hypot(x2[0], x2[1]), rB = hypot(x2[3], x2[4]);
    const double span = atan2(x2[1], x2[0]) + 2.0; /* from A to B through +y */
    const double arc = span - acos(rcyl / rA) - acos(rcyl / rB);
    assert_near(arc * 180 / pi, 169, 0.5);
    assert_near(r.length,
                sqrt(rA * rA - rcyl * rcyl) + sqrt(rB * rB - rcyl * rcyl) + rcyl * arc, 1e-9);
    assert_below(-r.polyline[4], 0.0); /* P on y > 0 (Q is past the +x axis, below) */
    /* the same after a short wrap: the walk leaves nothing behind */
    result again;
    solve_ok(p, 2, active, x0, &identity_pose, &again);
    solve_ok(p, 2, active, x2, &identity_pose, &again);
    assert_true(again.length == r.length);
    for (int i = 0; i < 6; ++i)
        assert_true(again.point_force[i] == r.point_force[i]);
    /* ends just off the surface, forced round the far side: 344 degrees,
     * beyond the walk */
    const double x3[6] = {0.0502, 0.002, 0, 0.0502, -0.002, 0};
    const tlbf_wrap_surface far = cylinder("pulley", rcyl, 0, -1);
    tlbf_sb_paths *pf = make_paths(1, &far, 2, 1, &w);
    tlbf_error err = {0, ""};
    assert_int_equal(solve(pf, 2, active, x3, &identity_pose, &r, &err), TLBF_ENUMERIC);
    assert_string_equal(err.message,
                        "tlbf_sb_paths_solve: path 'muscle': the wrap over pulley turns 344 "
                        "degrees; CablePath cannot solve wraps beyond 162 degrees (its geodesic "
                        "between the contact points may take the other way round; a lone sphere "
                        "or cylinder is walked there, up to 324 degrees)");
    tlbf_sb_paths_free(pf);
    tlbf_sb_paths_free(p);
}

/* ---------------------------------------------- ellipsoid = sphere */

static void test_round_ellipsoid_is_a_sphere(void **state)
{
    (void)state;
    tlbf_wrap_surface s[2] = {sphere("ball", 0.04), sphere("round egg", 0.04)};
    s[1].type = TLBF_WRAP_ELLIPSOID;
    s[1].radii[0] = s[1].radii[1] = s[1].radii[2] = 0.04;
    const tlbf_path_wrap w = {0, -1, -1}, we = {1, -1, -1};
    tlbf_sb_paths *ps = make_paths(2, s, 2, 1, &w), *pe = make_paths(2, s, 2, 1, &we);
    const int active[2] = {0, 1};
    const double x[6] = {-0.1, 0.01, 0.02, 0.09, 0.02, -0.01};
    result a, b;
    solve_ok(ps, 2, active, x, &identity_pose, &a);
    solve_ok(pe, 2, active, x, &identity_pose, &b);
    assert_int_equal(b.wrap_contact[0], 1);
    assert_near(b.length, a.length, 1e-8);
    for (int i = 0; i < 6; ++i)
        assert_near(b.point_force[i], a.point_force[i], 1e-6);
    tlbf_sb_paths_free(ps);
    tlbf_sb_paths_free(pe);
}

/* -------------------------------------------------------------- torus */

/* A path in a meridian plane over the tube's outer side: the meridian is a
 * geodesic, so the wrap is the circle's closed form; off the plane, the
 * forces are -dl/dx. OpenSim's outer radius is the centre circle's. */
static void test_torus_meridian_and_gradient(void **state)
{
    (void)state;
    tlbf_wrap_surface s = sphere("ring", 0);
    s.type = TLBF_WRAP_TORUS;
    s.inner_radius = 0.01, s.outer_radius = 0.04;
    const tlbf_path_wrap w = {0, -1, -1};
    tlbf_sb_paths *p = make_paths(1, &s, 2, 1, &w);
    const int active[2] = {0, 1};
    double x[6] = {0.045, 0, 0.05, 0.045, 0, -0.05};
    result r;
    solve_ok(p, 2, active, x, &identity_pose, &r);
    assert_int_equal(r.wrap_contact[0], 1);
    const double a = 0.01, d = sqrt(0.005 * 0.005 + 0.05 * 0.05);
    const double expected =
        2 * sqrt(d * d - a * a) + a * (2 * atan2(0.05, 0.005) - 2 * acos(a / d));
    assert_near(r.length, expected, 1e-6);
    /* off the meridian plane, through the hole, skimming the tube */
    double y[6] = {0.0, 0.033, 0.08, 0.004, 0.031, -0.07};
    tlbf_pose pose = identity_pose;
    solve_ok(p, 2, active, y, &pose, &r);
    assert_int_equal(r.wrap_contact[0], 1);
    const double point_tol[2] = {TORUS_FD_TOL, TORUS_FD_TOL};
    check_fd(p, 2, active, y, &pose, 1, point_tol, TORUS_FD_TOL);
    tlbf_sb_paths_free(p);
}

/* ------------------------------------------ against the analytic engine */

static double uniform(double lo, double hi)
{
    return lo + (hi - lo) * rand() / (double)RAND_MAX;
}

/* A random point at a distance in [lo, hi] from c. */
static void random_point(const double *c, double lo, double hi, double *x)
{
    double d[3], n;
    do {
        for (int i = 0; i < 3; ++i)
            d[i] = uniform(-1, 1);
        n = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    } while (n < 0.1 || n > 1);
    const double r = uniform(lo, hi);
    for (int i = 0; i < 3; ++i)
        x[i] = c[i] + r * d[i] / n;
}

/* Random three-point paths past a sphere or a cylinder, with and without a
 * quadrant: where both engines wrap the same surfaces, the same length to
 * 1e-6 m and the same unit forces to 1e-5 (the agreement figures;
 * CablePath's numerical geodesics set the floor). */
static void test_agrees_with_analytic_engine(void **state)
{
    (void)state;
    tlbf_wrap_surface s[4] = {sphere("ball", 0.03), cylinder("roll", 0.025, -1, 1),
                              sphere("cap", 0.03), cylinder("pulley", 0.025, 0, -1)};
    s[2].quadrant_axis = 1;
    s[2].quadrant_sign = 1;
    s[1].length = s[3].length = 1.0; /* the analytic engine wants a length */
    const tlbf_path_wrap wraps[4][1] = {{{0, -1, -1}}, {{1, -1, -1}}, {{2, -1, -1}}, {{3, -1, -1}}};
    const int active[3] = {0, 1, 2};
    int compared = 0, wrapped = 0, refused = 0;
    srand(11);
    for (int surf = 0; surf < 4; ++surf) {
        tlbf_path_layout layout = {"muscle", 3, 1, wraps[surf]};
        tlbf_sb_paths *p = make_paths(4, s, 3, 1, wraps[surf]);
        for (int trial = 0; trial < 60; ++trial) {
            tlbf_pose pose;
            rotation_xyz(uniform(-3, 3), uniform(-1.5, 1.5), uniform(-3, 3), pose.R);
            for (int i = 0; i < 3; ++i)
                pose.p[i] = uniform(-0.05, 0.05);
            double x[9];
            for (int k = 0; k < 3; ++k)
                random_point(pose.p, 0.045, 0.12, x + 3 * k);
            result a, b;
            tlbf_error err = {0, ""};
            tlbf_path_input in = {3, active, x, &pose};
            tlbf_path_solution out = {0, b.point_force, b.wrap_force, b.wrap_contact, NULL, 0, 0};
            const int rc_analytic = tlbf_wrap_path_solve(s, &layout, &in, &out, &err);
            if (rc_analytic) print_error("%s\n", err.message);
            assert_int_equal(rc_analytic, 0);
            if (solve(p, 3, active, x, &pose, &a, &err) != 0) {
                /* only the pulley's forced wraps round its far side, near half a
                 * turn or beyond, which CablePath cannot hold */
                assert_int_equal(surf, 3);
                assert_true(b.wrap_contact[0]);
                assert_true(strstr(err.message, "CablePath cannot solve wraps beyond") ||
                            strstr(err.message, "CablePath found no valid wrap over pulley"));
                ++refused;
                continue;
            }
            assert_int_equal(a.wrap_contact[0], b.wrap_contact[0]);
            ++compared;
            wrapped += a.wrap_contact[0];
            assert_near(a.length, out.length, 1e-6);
            for (int i = 0; i < 9; ++i)
                assert_near(a.point_force[i], b.point_force[i], 1e-5);
            for (int i = 0; i < 6; ++i)
                assert_near(a.wrap_force[i], b.wrap_force[i], 1e-5);
        }
        tlbf_sb_paths_free(p);
    }
    print_message("analytic vs CablePath: %d compared (%d wrapped), %d refused\n", compared,
                  wrapped, refused);
    assert_true(wrapped > 60);
    assert_true(refused < 24);
}

/* Two cylinders on one straight piece (an S): one CablePath over both,
 * against the analytic engine's settled passes. */
static void test_two_surfaces_on_one_piece(void **state)
{
    (void)state;
    tlbf_wrap_surface s[2] = {cylinder("upper", 0.02, -1, 1), cylinder("lower", 0.02, -1, 1)};
    s[0].length = s[1].length = 1.0;
    const tlbf_path_wrap w[2] = {{0, -1, -1}, {1, -1, -1}};
    tlbf_path_layout layout = {"muscle", 2, 2, w};
    tlbf_sb_paths *p = make_paths(2, s, 2, 2, w);
    tlbf_pose poses[2] = {identity_pose, identity_pose};
    poses[0].p[0] = -0.03, poses[0].p[1] = 0.01;
    poses[1].p[0] = 0.03, poses[1].p[1] = -0.01;
    const int active[2] = {0, 1};
    for (int k = 0; k < 8; ++k) {
        const double x[6] = {-0.1, -0.02 + 0.004 * k, 0.01, 0.1, 0.02 - 0.004 * k, -0.01};
        result a, b;
        solve_ok(p, 2, active, x, poses, &a);
        tlbf_error err = {0, ""};
        tlbf_path_input in = {2, active, x, poses};
        tlbf_path_solution out = {0, b.point_force, b.wrap_force, b.wrap_contact, NULL, 0, 0};
        assert_int_equal(tlbf_wrap_path_solve(s, &layout, &in, &out, &err), 0);
        assert_int_equal(a.wrap_contact[0], 1);
        assert_int_equal(a.wrap_contact[1], 1);
        assert_int_equal(b.wrap_contact[0], 1);
        assert_int_equal(b.wrap_contact[1], 1);
        assert_near(a.length, out.length, 1e-6); /* measured: 8e-8 */
        for (int i = 0; i < 6; ++i)
            assert_near(a.point_force[i], b.point_force[i], 1e-6);
        for (int i = 0; i < 12; ++i)
            assert_near(a.wrap_force[i], b.wrap_force[i], 1e-5);
    }
    tlbf_sb_paths_free(p);
}

/* ----------------------------------------------------- one per thread */

enum { thread_steps = 60 };

typedef struct {
    double length[thread_steps];
    int failures;
} thread_sweep;

/* An ellipsoid sweep on an engine of its own (Simbody's geodesic scratch
 * lives in the surfaces, so engines must not be shared). */
static void *ellipsoid_sweep(void *arg)
{
    thread_sweep *out = arg;
    tlbf_wrap_surface s = sphere("egg", 0);
    s.type = TLBF_WRAP_ELLIPSOID;
    s.radii[0] = 0.04, s.radii[1] = 0.025, s.radii[2] = 0.03;
    const tlbf_path_wrap w = {0, -1, -1};
    tlbf_path_layout layout = {"muscle", 2, 1, &w};
    tlbf_sb_paths *p = NULL;
    tlbf_error err = {0, ""};
    out->failures = tlbf_sb_paths_create(1, &s, 1, &layout, &p, &err) != 0;
    const int active[2] = {0, 1};
    for (int k = 0; k < thread_steps && p; ++k) {
        const double t = 0.5 + 2.0 * k / thread_steps;
        const double x[6] = {-0.1, 0.004, 0.01, 0.1 * cos(t), 0.03 * sin(t), -0.01};
        result r;
        out->failures += solve(p, 2, active, x, &identity_pose, &r, &err) != 0;
        out->length[k] = r.length;
    }
    tlbf_sb_paths_free(p);
    return NULL;
}

static void test_one_engine_per_thread(void **state)
{
    (void)state;
    thread_sweep serial, a, b;
    ellipsoid_sweep(&serial);
    pthread_t ta, tb;
    assert_int_equal(pthread_create(&ta, NULL, ellipsoid_sweep, &a), 0);
    assert_int_equal(pthread_create(&tb, NULL, ellipsoid_sweep, &b), 0);
    pthread_join(ta, NULL);
    pthread_join(tb, NULL);
    assert_int_equal(serial.failures + a.failures + b.failures, 0);
    for (int k = 0; k < thread_steps; ++k) {
        assert_near(a.length[k], serial.length[k], 0);
        assert_near(b.length[k], serial.length[k], 0);
    }
}

/* ------------------------------------------------------------- errors */

static void test_errors(void **state)
{
    (void)state;
    tlbf_wrap_surface s = sphere("humeral head", -0.02);
    const tlbf_path_wrap w = {0, -1, -1};
    tlbf_path_layout layout = {"DELT1", 2, 1, &w};
    tlbf_sb_paths *p = NULL;
    tlbf_error err = {0, ""};
    assert_int_equal(tlbf_sb_paths_create(1, &s, 1, &layout, &p, &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "tlbf_sb_paths_create: surface 'humeral head': radius -0.02 "
                        "must be positive");
    assert_null(p);

    s.radius = 0.02;
    const tlbf_path_wrap bad = {0, 1, 5};
    layout.wraps = &bad;
    assert_int_equal(tlbf_sb_paths_create(1, &s, 1, &layout, &p, &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "tlbf_sb_paths_create: path 'DELT1': wrap 0 point range "
                        "1..5 is not within 0..1 (or -1 -1)");

    layout.wraps = &w;
    assert_int_equal(tlbf_sb_paths_create(1, &s, 1, &layout, &p, &err), 0);
    const int active[2] = {0, 1};
    const double same[6] = {0.1, 0, 0, 0.1, 0, 0};
    result r;
    assert_int_equal(solve(p, 2, active, same, &identity_pose, &r, &err), TLBF_ENUMERIC);
    assert_string_equal(err.message,
                        "tlbf_sb_paths_solve: path 'DELT1': points 0 and 1 coincide "
                        "(no direction for the tension)");
    const double nan_x[6] = {0.1, 0, 0, NAN, 0, 0};
    assert_int_equal(solve(p, 2, active, nan_x, &identity_pose, &r, &err), TLBF_EINVAL);
    assert_string_equal(err.message, "tlbf_sb_paths_solve: path 'DELT1': point 1 is not finite");
    tlbf_pose skew = identity_pose;
    skew.R[0] = 2;
    const double x[6] = {0.1, 0, 0, -0.1, 0.001, 0};
    assert_int_equal(solve(p, 2, active, x, &skew, &r, &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "tlbf_sb_paths_solve: path 'DELT1': pose of wrap 0 (humeral "
                        "head) is not a finite rotation and translation");
    /* a point inside the surface: OpenSim does not wrap, neither does the engine */
    const double inside[6] = {0.01, 0, 0, -0.1, 0.001, 0};
    assert_int_equal(solve(p, 2, active, inside, &identity_pose, &r, &err), 0);
    assert_int_equal(r.wrap_contact[0], 0);
    assert_near(r.length, dist3(inside, inside + 3), 1e-15);
    tlbf_sb_paths_free(p);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_via_points_closed_form),
        cmocka_unit_test(test_cylinder_moment_arm_and_lift_off),
        cmocka_unit_test(test_sphere_great_circle),
        cmocka_unit_test(test_forces_are_length_gradient),
        cmocka_unit_test(test_sweep_order_does_not_matter),
        cmocka_unit_test(test_large_jump_keeps_side),
        cmocka_unit_test(test_round_ellipsoid_is_a_sphere),
        cmocka_unit_test(test_torus_meridian_and_gradient),
        cmocka_unit_test(test_agrees_with_analytic_engine),
        cmocka_unit_test(test_two_surfaces_on_one_piece),
        cmocka_unit_test(test_one_engine_per_thread),
        cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
