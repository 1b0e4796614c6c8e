/* test_wrap_paths.c - the analytic path engine (muscles/wrap_*.c).
 *
 * References: closed forms (a cylinder round a joint axis: moment arm =
 * radius while wrapped, the straight-line value lifted off, touch-down
 * where the tangency condition says; a sphere in a great-circle plane),
 * central finite differences of the length in every point coordinate and
 * in the surface pose (the unit-tension forces are -dl/dx), Newton's third
 * law (zero net force and moment), hand-computed quadrant and range cases,
 * and the exact error codes and messages. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"
#include "tlbf_muscle.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static const double PI = 3.14159265358979323846;

enum { rig_points = 8, rig_wraps = 4 };

/* One path with its own buffers. */
typedef struct rig {
    tlbf_wrap_surface surf[rig_wraps];
    tlbf_path_wrap wraps[rig_wraps];
    tlbf_path_layout layout;
    int active[rig_points];
    double points[3 * rig_points];
    tlbf_pose pose[rig_wraps];
    tlbf_path_input in;
    double point_force[3 * rig_points], wrap_force[6 * rig_wraps];
    int contact[rig_wraps];
    double polyline[3 * TLBF_WRAP_POLYLINE_MAX(rig_points, rig_wraps)];
    tlbf_path_solution sol;
} rig;

static void pose_identity(tlbf_pose *p)
{
    memset(p, 0, sizeof *p);
    p->R[0] = p->R[4] = p->R[8] = 1.0;
}

/* Rodrigues: the rotation by |w| about w (column-major). */
static void rotation(const double w[3], double R[9])
{
    const double t = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    double k[3] = {0.0, 0.0, 1.0};
    if (t > 0.0)
        for (int i = 0; i < 3; ++i)
            k[i] = w[i] / t;
    const double c = cos(t), s = sin(t), v = 1.0 - c;
    const double K[9] = {0, k[2], -k[1], -k[2], 0, k[0], k[1], -k[0], 0}; /* column-major [k]x */
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            R[i + 3 * j] = (i == j ? c : 0.0) + s * K[i + 3 * j] + v * k[i] * k[j];
}

static void mat_mul(const double A[9], const double B[9], double C[9])
{
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double s = 0.0;
            for (int k = 0; k < 3; ++k)
                s += A[i + 3 * k] * B[k + 3 * j];
            C[i + 3 * j] = s;
        }
}

/* x_G = R x_S + p */
static void pose_apply(const tlbf_pose *p, const double s[3], double g[3])
{
    for (int i = 0; i < 3; ++i)
        g[i] = p->p[i] + p->R[i] * s[0] + p->R[i + 3] * s[1] + p->R[i + 6] * s[2];
}

static void rig_init(rig *r, int n_points, int n_wraps)
{
    memset(r, 0, sizeof *r);
    r->layout.name = "test_muscle";
    r->layout.n_points = n_points;
    r->layout.n_wraps = n_wraps;
    r->layout.wraps = r->wraps;
    for (int k = 0; k < n_points; ++k)
        r->active[k] = k;
    for (int w = 0; w < n_wraps; ++w) {
        r->wraps[w].surface = w;
        r->wraps[w].first_point = r->wraps[w].last_point = -1;
        r->surf[w].quadrant_axis = -1;
        r->surf[w].name = w == 0 ? "wrap_a" : "wrap_b";
        pose_identity(&r->pose[w]);
    }
    r->in.n_active = n_points;
    r->in.active = r->active;
    r->in.points = r->points;
    r->in.wrap_pose = r->pose;
    r->sol.point_force = r->point_force;
    r->sol.wrap_force = r->wrap_force;
    r->sol.wrap_contact = r->contact;
    r->sol.polyline = r->polyline;
    r->sol.max_polyline = TLBF_WRAP_POLYLINE_MAX(rig_points, rig_wraps);
}

static void set_point(rig *r, int k, double x, double y, double z)
{
    r->points[3 * k] = x;
    r->points[3 * k + 1] = y;
    r->points[3 * k + 2] = z;
}

static void sphere(rig *r, int w, double radius)
{
    r->surf[w].type = TLBF_WRAP_SPHERE;
    r->surf[w].radius = radius;
}

static void cylinder(rig *r, int w, double radius, double length)
{
    r->surf[w].type = TLBF_WRAP_CYLINDER;
    r->surf[w].radius = radius;
    r->surf[w].length = length;
}

static int rig_solve(rig *r, tlbf_error *err)
{
    return tlbf_wrap_path_solve(r->surf, &r->layout, &r->in, &r->sol, err);
}

static void solve_ok(rig *r)
{
    tlbf_error err = {0};
    const int rc = rig_solve(r, &err);
    if (rc) fail_msg("solve failed (%d): %s", rc, err.message);
}

/* The length alone, on a copy (so r's own solution stays). */
static double length_of(const rig *r, int *contact_out)
{
    rig c = *r;
    c.layout.wraps = c.wraps;
    c.in.active = c.active;
    c.in.points = c.points;
    c.in.wrap_pose = c.pose;
    c.sol.point_force = c.point_force;
    c.sol.wrap_force = c.wrap_force;
    c.sol.wrap_contact = c.contact;
    c.sol.polyline = NULL;
    solve_ok(&c);
    if (contact_out) memcpy(contact_out, c.contact, sizeof c.contact);
    return c.sol.length;
}

static double dist(const double *a, const double *b)
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                (a[2] - b[2]) * (a[2] - b[2]));
}

/* ------------------------------------------- cylinder about a joint axis */

/* A fixed point P0 = (rho0, 0, z0) and a point on an arm rotating about
 * the cylinder's axis (z), P1 = (rho1 cos t, rho1 sin t, z1). The segment
 * touches the circle when t = a0 + a1 (a = acos(r / rho)); beyond, the path
 * is the helix of planar length s = t0 + t1 + r (t - a0 - a1) and length
 * sqrt(s^2 + dz^2), whose moment arm -dl/dt is -r s / l; before, the
 * straight line with dl/dt = rho0 rho1 sin t / l. */
static void cylinder_sweep(double z0, double z1)
{
    const double r = 0.04, rho0 = 0.15, rho1 = 0.11;
    const double a0 = acos(r / rho0), a1 = acos(r / rho1), touch = a0 + a1;
    const double tan0 = sqrt(rho0 * rho0 - r * r), tan1 = sqrt(rho1 * rho1 - r * r);
    const double dz = z1 - z0;
    rig rg;
    rig_init(&rg, 2, 1);
    cylinder(&rg, 0, r, 1.0);
    set_point(&rg, 0, rho0, 0.0, z0);
    const int steps = 2000;
    double prev_length = 0.0;
    int prev_contact = 0, transitions = 0;
    for (int i = 0; i <= steps; ++i) {
        const double t = 0.2 + (2.0 * PI - 0.4) * i / steps;
        set_point(&rg, 1, rho1 * cos(t), rho1 * sin(t), z1);
        solve_ok(&rg);
        const double *p1 = rg.points + 3, *f1 = rg.point_force + 3;
        /* moment of the force on the arm point about the axis = -dl/dt */
        const double arm = p1[0] * f1[1] - p1[1] * f1[0];
        const int wrapped = t > touch && t < 2.0 * PI - touch;
        assert_int_equal(rg.contact[0], wrapped);
        double length, want_arm;
        if (wrapped) {
            const double s = tan0 + tan1 + r * (t > PI ? 2.0 * PI - t - touch : t - touch);
            length = hypot(s, dz);
            want_arm = (t > PI ? 1.0 : -1.0) * r * s / length;
        } else {
            length = sqrt(rho0 * rho0 + rho1 * rho1 - 2.0 * rho0 * rho1 * cos(t) + dz * dz);
            want_arm = -rho0 * rho1 * sin(t) / length;
        }
        assert_near(rg.sol.length, length, 1e-14);
        assert_near(arm, want_arm, 1e-12);
        if (wrapped && fabs(dz) == 0.0) assert_near(fabs(arm), r, 1e-15);
        if (i > 0) {
            /* continuity: no jump larger than the arm can sweep in one step */
            assert_below(fabs(rg.sol.length - prev_length), rho1 * (2.0 * PI / steps) * 1.01);
            transitions += rg.contact[0] != prev_contact;
        }
        prev_length = rg.sol.length;
        prev_contact = rg.contact[0];
    }
    assert_int_equal(transitions, 2); /* touch-down at a0 + a1, lift-off at 2 pi - a0 - a1 */
}

static void test_cylinder_joint_axis_planar(void **state)
{
    (void)state;
    cylinder_sweep(0.0, 0.0);
}

static void test_cylinder_joint_axis_helix(void **state)
{
    (void)state;
    cylinder_sweep(-0.03, 0.05);
}

/* Touch-down in a sweep lands where the tangency condition says: bisect
 * the contact flag and compare with a0 + a1. */
static void test_cylinder_touchdown_position(void **state)
{
    (void)state;
    const double r = 0.04, rho0 = 0.15, rho1 = 0.11;
    rig rg;
    rig_init(&rg, 2, 1);
    cylinder(&rg, 0, r, 1.0);
    set_point(&rg, 0, rho0, 0.0, 0.0);
    double lo = 0.1, hi = 3.0;
    for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        set_point(&rg, 1, rho1 * cos(mid), rho1 * sin(mid), 0.01);
        solve_ok(&rg);
        if (rg.contact[0])
            hi = mid;
        else
            lo = mid;
    }
    assert_near(0.5 * (lo + hi), acos(r / rho0) + acos(r / rho1), 1e-12);
}

/* ------------------------------------------------------ sphere, closed form */

/* Points at distances d0, d1 from the centre, angle g apart, in a great-
 * circle plane of a sphere at a general pose: wrapped iff g > a0 + a1, then
 * l = t0 + t1 + r (g - a0 - a1); else the chord. */
static void test_sphere_great_circle(void **state)
{
    (void)state;
    const double r = 0.03, d0 = 0.09, d1 = 0.07;
    const double a0 = acos(r / d0), a1 = acos(r / d1);
    const double tan0 = sqrt(d0 * d0 - r * r), tan1 = sqrt(d1 * d1 - r * r);
    rig rg;
    rig_init(&rg, 2, 1);
    sphere(&rg, 0, r);
    const double w[3] = {0.3, -0.7, 0.4};
    rotation(w, rg.pose[0].R);
    rg.pose[0].p[0] = 0.1;
    rg.pose[0].p[1] = -0.2;
    rg.pose[0].p[2] = 0.05;
    int transitions = 0, prev = 0;
    for (int i = 0; i <= 400; ++i) {
        const double g = 0.3 + 2.7 * i / 400.0;
        /* in the surface frame: the plane spanned by (1,1,0)/sqrt2 and z */
        const double s0[3] = {d0 / sqrt(2.0), d0 / sqrt(2.0), 0.0};
        const double s1[3] = {d1 * cos(g) / sqrt(2.0), d1 * cos(g) / sqrt(2.0), d1 * sin(g)};
        pose_apply(&rg.pose[0], s0, rg.points);
        pose_apply(&rg.pose[0], s1, rg.points + 3);
        solve_ok(&rg);
        const int wrapped = g > a0 + a1;
        assert_int_equal(rg.contact[0], wrapped);
        const double want = wrapped ? tan0 + tan1 + r * (g - a0 - a1)
                                    : sqrt(d0 * d0 + d1 * d1 - 2.0 * d0 * d1 * cos(g));
        assert_near(rg.sol.length, want, 1e-14);
        if (wrapped) {
            /* the drawn arc lies on the sphere */
            for (int k = 0; k < rg.sol.n_polyline; ++k) {
                const double *x = rg.polyline + 3 * k;
                if (k > 0 && k + 1 < rg.sol.n_polyline)
                    assert_near(dist(x, rg.pose[0].p), r, 1e-14);
            }
        }
        transitions += i > 0 && rg.contact[0] != prev;
        prev = rg.contact[0];
    }
    assert_int_equal(transitions, 1);
}

/* ------------------------------------------ finite differences, random */

static unsigned long long rng_state = 0x9E3779B97F4A7C15ull;
static double uniform(double lo, double hi)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return lo + (hi - lo) * (double)(rng_state >> 11) / 9007199254740992.0;
}

/* A random point at distance in [lo, hi] from c. */
static void random_point_near(const double c[3], double lo, double hi, double *x)
{
    double v[3], n;
    do {
        for (int i = 0; i < 3; ++i)
            v[i] = uniform(-1.0, 1.0);
        n = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    } while (n < 0.1 || n > 1.0);
    const double d = uniform(lo, hi);
    for (int i = 0; i < 3; ++i)
        x[i] = c[i] + d * v[i] / n;
}

static void random_pose(tlbf_pose *p, const double centre[3])
{
    const double w[3] = {uniform(-2, 2), uniform(-2, 2), uniform(-2, 2)};
    rotation(w, p->R);
    for (int i = 0; i < 3; ++i)
        p->p[i] = centre[i];
}

typedef struct fd_stats {
    double worst; /* largest |analytic - fd| / max(1, |analytic|) */
    int checked;  /* configurations checked */
    int wrapped;  /* of which with contact */
    int skipped;  /* a perturbation changed the contact set */
    double last;  /* this configuration's gap */
} fd_stats;

/* Central differences of the length in every point coordinate and every
 * surface translation and small rotation (about the surface origin). */
static void fd_check(const rig *base, fd_stats *st)
{
    /* the truncation error goes as h^2 / (tangent length)^2: small h */
    const double h = 1e-7;
    rig r = *base;
    r.layout.wraps = r.wraps;
    r.in.active = r.active;
    r.in.points = r.points;
    r.in.wrap_pose = r.pose;
    r.sol.point_force = r.point_force;
    r.sol.wrap_force = r.wrap_force;
    r.sol.wrap_contact = r.contact;
    r.sol.polyline = NULL;
    solve_ok(&r);
    int contact[rig_wraps], cp[rig_wraps], cm[rig_wraps];
    memcpy(contact, r.contact, sizeof contact);
    const int nw = r.layout.n_wraps;
    const int n_dof = 3 * r.in.n_active + 6 * nw;
    double fd[3 * rig_points + 6 * rig_wraps], an[3 * rig_points + 6 * rig_wraps];
    for (int d = 0; d < n_dof; ++d) {
        rig p = r, m = r;
        p.in.points = p.points;
        m.in.points = m.points;
        p.in.wrap_pose = p.pose;
        m.in.wrap_pose = m.pose;
        if (d < 3 * r.in.n_active) {
            p.points[d] += h;
            m.points[d] -= h;
            an[d] = r.point_force[d];
        } else {
            const int w = (d - 3 * r.in.n_active) / 6, c = (d - 3 * r.in.n_active) % 6;
            an[d] = r.wrap_force[6 * w + c];
            if (c >= 3) {
                p.pose[w].p[c - 3] += h;
                m.pose[w].p[c - 3] -= h;
            } else {
                double wv[3] = {0, 0, 0}, Rd[9];
                wv[c] = h;
                rotation(wv, Rd);
                mat_mul(Rd, r.pose[w].R, p.pose[w].R);
                wv[c] = -h;
                rotation(wv, Rd);
                mat_mul(Rd, r.pose[w].R, m.pose[w].R);
            }
        }
        const double lp = length_of(&p, cp), lm = length_of(&m, cm);
        if (memcmp(cp, contact, (size_t)nw * sizeof(int)) ||
            memcmp(cm, contact, (size_t)nw * sizeof(int))) {
            st->skipped++;
            return;
        }
        fd[d] = -(lp - lm) / (2.0 * h);
    }
    st->last = 0.0;
    for (int d = 0; d < n_dof; ++d)
        st->last = fmax(st->last, fabs(an[d] - fd[d]) / fmax(1.0, fabs(an[d])));
    st->worst = fmax(st->worst, st->last);
    st->checked++;
    for (int w = 0; w < nw; ++w)
        if (contact[w]) {
            st->wrapped++;
            break;
        }
}

/* Sum of forces and of moments about the ground origin: zero. */
static void check_equilibrium(const rig *r)
{
    double f[3] = {0, 0, 0}, m[3] = {0, 0, 0};
    for (int k = 0; k < r->in.n_active; ++k) {
        const double *x = r->points + 3 * k, *u = r->point_force + 3 * k;
        for (int i = 0; i < 3; ++i)
            f[i] += u[i];
        m[0] += x[1] * u[2] - x[2] * u[1];
        m[1] += x[2] * u[0] - x[0] * u[2];
        m[2] += x[0] * u[1] - x[1] * u[0];
    }
    for (int w = 0; w < r->layout.n_wraps; ++w) {
        const double *mw = r->wrap_force + 6 * w, *fw = mw + 3, *p = r->pose[w].p;
        for (int i = 0; i < 3; ++i) {
            f[i] += fw[i];
            m[i] += mw[i];
        }
        m[0] += p[1] * fw[2] - p[2] * fw[1];
        m[1] += p[2] * fw[0] - p[0] * fw[2];
        m[2] += p[0] * fw[1] - p[1] * fw[0];
    }
    for (int i = 0; i < 3; ++i) {
        assert_near(f[i], 0.0, 1e-13);
        assert_near(m[i], 0.0, 1e-13);
    }
}

/* Random two-point paths across one surface, with and without quadrants. */
static void random_single(tlbf_wrap_type type, fd_stats *st)
{
    for (int trial = 0; trial < 300; ++trial) {
        rig r;
        rig_init(&r, 2 + trial % 2, 1);
        const double c[3] = {uniform(-0.1, 0.1), uniform(-0.1, 0.1), uniform(-0.1, 0.1)};
        const double radius = uniform(0.01, 0.05);
        if (type == TLBF_WRAP_SPHERE)
            sphere(&r, 0, radius);
        else
            cylinder(&r, 0, radius, 10.0 * radius);
        if (trial % 3 == 1) {
            r.surf[0].quadrant_axis = type == TLBF_WRAP_SPHERE ? (trial / 3) % 3 : (trial / 3) % 2;
            r.surf[0].quadrant_sign = trial % 2 ? 1 : -1;
        }
        random_pose(&r.pose[0], c);
        for (int k = 0; k < r.in.n_active; ++k)
            random_point_near(c, 1.3 * radius, 4.0 * radius, r.points + 3 * k);
        solve_ok(&r);
        check_equilibrium(&r);
        fd_check(&r, st);
    }
}

static void report_fd(const char *what, const fd_stats *st)
{
    printf("  %s: %d configurations (%d wrapped, %d skipped at a transition), worst relative "
           "gap force vs -dl/dx %.2e\n",
           what, st->checked, st->wrapped, st->skipped, st->worst);
}

static void test_fd_sphere(void **state)
{
    (void)state;
    fd_stats st = {0};
    random_single(TLBF_WRAP_SPHERE, &st);
    report_fd("sphere", &st);
    assert_true(st.wrapped >= 50);
    assert_below(st.skipped, 30);
    assert_below(st.worst, 1e-7);
}

static void test_fd_cylinder(void **state)
{
    (void)state;
    fd_stats st = {0};
    random_single(TLBF_WRAP_CYLINDER, &st);
    report_fd("cylinder", &st);
    assert_true(st.wrapped >= 50);
    assert_below(st.skipped, 30);
    assert_below(st.worst, 1e-7);
}

/* Two surfaces on one path, via points between: the passes settle on a
 * locally shortest path, so the forces stay exact gradients. */
static void test_fd_two_wraps(void **state)
{
    (void)state;
    fd_stats st = {0};
    int both = 0;
    for (int trial = 0; trial < 200; ++trial) {
        rig r;
        rig_init(&r, 3, 2);
        const double c0[3] = {0.0, 0.0, 0.0}, c1[3] = {0.12, uniform(-0.01, 0.01), 0.0};
        sphere(&r, 0, uniform(0.02, 0.03));
        cylinder(&r, 1, uniform(0.02, 0.03), 0.3);
        if (trial % 2) sphere(&r, 1, r.surf[1].radius);
        random_pose(&r.pose[0], c0);
        random_pose(&r.pose[1], c1);
        set_point(&r, 0, -0.08, uniform(-0.01, 0.01), uniform(-0.01, 0.01));
        set_point(&r, 1, 0.06, uniform(-0.06, -0.04), uniform(-0.01, 0.01));
        set_point(&r, 2, 0.2, uniform(-0.01, 0.01), uniform(-0.01, 0.01));
        solve_ok(&r);
        check_equilibrium(&r);
        both += r.contact[0] && r.contact[1];
        fd_check(&r, &st);
    }
    report_fd("two wraps", &st);
    printf("  two wraps: %d of 200 with both surfaces in contact\n", both);
    assert_true(both >= 20);
    assert_below(st.worst, 1e-7);
}

/* Two cylinders wrapping one segment in turn (the second wraps a segment
 * that ends at the first one's tangent point). */
static void test_fd_chained_wraps(void **state)
{
    (void)state;
    fd_stats st = {0};
    int both = 0;
    for (int trial = 0; trial < 100; ++trial) {
        rig r;
        rig_init(&r, 2, 2);
        cylinder(&r, 0, 0.02, 0.5);
        cylinder(&r, 1, 0.02, 0.5);
        const double c0[3] = {0.0, 0.0, 0.0}, c1[3] = {0.08, 0.035, 0.0};
        const double w0[3] = {uniform(-0.2, 0.2), uniform(-0.2, 0.2), 0.0};
        const double w1[3] = {uniform(-0.2, 0.2), uniform(-0.2, 0.2), 0.0};
        rotation(w0, r.pose[0].R);
        rotation(w1, r.pose[1].R);
        memcpy(r.pose[0].p, c0, sizeof c0);
        memcpy(r.pose[1].p, c1, sizeof c1);
        /* over the first cylinder, under the second: an S */
        set_point(&r, 0, -0.1, uniform(0.005, 0.015), uniform(-0.02, 0.02));
        set_point(&r, 1, 0.18, uniform(0.025, 0.035), uniform(-0.02, 0.02));
        solve_ok(&r);
        check_equilibrium(&r);
        both += r.contact[0] && r.contact[1];
        fd_check(&r, &st);
    }
    report_fd("chained cylinders", &st);
    assert_true(both >= 20);
    assert_below(st.worst, 1e-7);
}

/* ---------------------------------------------------------- ellipsoid */

static int compare_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static const tlbf_wrap_method methods[3] = {TLBF_WRAP_METHOD_HYBRID, TLBF_WRAP_METHOD_MIDPOINT,
                                            TLBF_WRAP_METHOD_AXIAL};
static const char *const method_names[3] = {"hybrid", "midpoint", "axial"};

static void ellipsoid(rig *r, int w, double a, double b, double c, tlbf_wrap_method method)
{
    r->surf[w].type = TLBF_WRAP_ELLIPSOID;
    r->surf[w].radii[0] = a;
    r->surf[w].radii[1] = b;
    r->surf[w].radii[2] = c;
    r->surf[w].method = method;
}

/* An ellipsoid with equal semi-axes is a sphere: every method's plane holds
 * the centre, so the wrap is the great circle, forces included. */
static void test_ellipsoid_equal_axes_is_sphere(void **state)
{
    (void)state;
    for (int trial = 0; trial < 60; ++trial) {
        rig s, e;
        rig_init(&s, 2, 1);
        const double c[3] = {0.01, -0.02, 0.03};
        sphere(&s, 0, 0.03);
        random_pose(&s.pose[0], c);
        random_point_near(c, 0.04, 0.1, s.points);
        random_point_near(c, 0.04, 0.1, s.points + 3);
        solve_ok(&s);
        e = s;
        e.layout.wraps = e.wraps;
        e.in.active = e.active;
        e.in.points = e.points;
        e.in.wrap_pose = e.pose;
        e.sol.point_force = e.point_force;
        e.sol.wrap_force = e.wrap_force;
        e.sol.wrap_contact = e.contact;
        e.sol.polyline = e.polyline;
        ellipsoid(&e, 0, 0.03, 0.03, 0.03, methods[trial % 3]);
        solve_ok(&e);
        assert_int_equal(e.contact[0], s.contact[0]);
        assert_near(e.sol.length, s.sol.length, 1e-13);
        for (int i = 0; i < 6; ++i) {
            assert_near(e.point_force[i], s.point_force[i], 1e-9);
            assert_near(e.wrap_force[i], s.wrap_force[i], 1e-9);
        }
    }
}

/* Planar reference for a path in the z = 0 symmetry plane of an ellipsoid:
 * tangent points by bisection of the tangency condition (P - E(t)) . N(t)
 * = 0 over the ellipse's parameter, arc by the trapezoid rule on 2e5
 * pieces; independent of the engine's affine map to the unit circle. */
static double ellipse_tangent(double a, double b, const double p[2], double lo, double hi)
{
    for (int it = 0; it < 200; ++it) {
        const double mid = 0.5 * (lo + hi);
        const double gl = (p[0] - a * cos(lo)) * cos(lo) / a + (p[1] - b * sin(lo)) * sin(lo) / b;
        const double gm =
            (p[0] - a * cos(mid)) * cos(mid) / a + (p[1] - b * sin(mid)) * sin(mid) / b;
        if ((gl < 0.0) == (gm < 0.0))
            lo = mid;
        else
            hi = mid;
    }
    return 0.5 * (lo + hi);
}

static void test_ellipsoid_symmetry_plane(void **state)
{
    (void)state;
    const double a = 0.05, b = 0.03, c = 0.04;
    /* P0 upper left, P1 upper right, the chord through the ellipse: the
     * path goes over the top (y > 0) */
    const double p0[2] = {-0.09, 0.02}, p1[2] = {0.08, 0.015};
    /* tangent parameters: from p0 on the upper left quarter, p1 upper right */
    const double t0 = ellipse_tangent(a, b, p0, PI / 2, PI),
                 t1 = ellipse_tangent(a, b, p1, 0.0, PI / 2);
    double arc = 0.0;
    const int n = 200000;
    for (int i = 0; i < n; ++i) {
        const double ta = t1 + (t0 - t1) * i / n, tb = t1 + (t0 - t1) * (i + 1) / n;
        arc += hypot(a * (cos(tb) - cos(ta)), b * (sin(tb) - sin(ta)));
    }
    const double e0[2] = {a * cos(t0), b * sin(t0)}, e1[2] = {a * cos(t1), b * sin(t1)};
    const double want =
        hypot(p0[0] - e0[0], p0[1] - e0[1]) + arc + hypot(p1[0] - e1[0], p1[1] - e1[1]);
    for (int m = 0; m < 3; ++m) {
        rig r;
        rig_init(&r, 2, 1);
        ellipsoid(&r, 0, a, b, c, methods[m]);
        set_point(&r, 0, p0[0], p0[1], 0.0);
        set_point(&r, 1, p1[0], p1[1], 0.0);
        solve_ok(&r);
        assert_int_equal(r.contact[0], 1);
        assert_near(r.sol.length, want, 1e-10);
        for (int k = 1; k + 1 < r.sol.n_polyline; ++k) { /* the drawn arc is on the surface */
            const double *x = r.polyline + 3 * k;
            assert_near((x[0] / a) * (x[0] / a) + (x[1] / b) * (x[1] / b) + (x[2] / c) * (x[2] / c),
                        1.0, 1e-12);
        }
        assert_int_equal(r.sol.n_polyline, 4 + TLBF_WRAP_ARC_SAMPLES);
        /* in a symmetry plane the planar path is a geodesic: exact forces */
        fd_stats st = {0};
        fd_check(&r, &st);
        assert_int_equal(st.checked, 1);
        assert_below(st.worst, 1e-7);
    }
}

/* Random configurations: OpenSim's plane makes the length shortest only
 * within the plane, and the plane turns with the ends; the engine adds the
 * plane's tilt (through c1's dependence on the ends by each method) to the
 * unit-tension forces, which must then be -dl/dx by central differences
 * (docs/paths.md quotes these figures). */
static void test_ellipsoid_gradient(void **state)
{
    (void)state;
    for (int m = 0; m < 3; ++m) {
        fd_stats st = {0};
        double gaps[150];
        int n_gaps = 0;
        for (int trial = 0; trial < 150; ++trial) {
            rig r;
            rig_init(&r, 2, 1);
            const double c[3] = {uniform(-0.05, 0.05), uniform(-0.05, 0.05), 0.0};
            ellipsoid(&r, 0, uniform(0.02, 0.05), uniform(0.02, 0.05), uniform(0.02, 0.05),
                      methods[m]);
            if (trial % 3 == 1) {
                r.surf[0].quadrant_axis = (trial / 3) % 3;
                r.surf[0].quadrant_sign = trial % 2 ? 1 : -1;
            }
            random_pose(&r.pose[0], c);
            /* ends roughly opposite, so that most segments pierce */
            random_point_near(c, 0.07, 0.15, r.points);
            double across[3];
            random_point_near(c, 0.0, 0.03, across);
            const double k = -uniform(0.6, 1.5);
            for (int i = 0; i < 3; ++i)
                r.points[3 + i] = c[i] + k * (r.points[i] - c[i]) + (across[i] - c[i]);
            solve_ok(&r);
            check_equilibrium(&r);
            const int checked = st.checked;
            fd_check(&r, &st);
            if (st.checked > checked) gaps[n_gaps++] = st.last;

        }
        char what[64];
        snprintf(what, sizeof what, "ellipsoid, %s", method_names[m]);
        report_fd(what, &st);
        qsort(gaps, (size_t)n_gaps, sizeof gaps[0], compare_double);
        const double median = gaps[n_gaps / 2], p90 = gaps[(9 * n_gaps) / 10];
        printf("  ellipsoid, %s: gap median %.2e, 90th percentile %.2e\n", method_names[m], median,
               p90);

        assert_true(st.wrapped >= 100);
        /* the differences' own error (h = 1e-7 against the closest-point
         * iterations' round-off) is 1e-10 to 1e-5; a missing tilt term
         * was 1e-2 to 1e4 */
        assert_below(median, 1e-8);
        assert_below(p90, 1e-6);
        assert_below(st.worst, 1e-4);
    }
}

/* -------------------------------------------------------------- torus */

static void torus(rig *r, int w, double tube, double ring)
{
    r->surf[w].type = TLBF_WRAP_TORUS;
    r->surf[w].inner_radius = tube;
    r->surf[w].outer_radius = ring;
}

/* Through the hole, parallel to the axis, at x = R - d (d < tube radius
 * r): the closest ring point is (R, 0, 0), the cylinder there runs along
 * -y and the path wraps on the hole's side. In the cylinder's cross-section
 * the ends are (d, +-h): l = 2 sqrt(d^2 + h^2 - r^2) + r (2 atan2(h, d) -
 * 2 acos(r / sqrt(d^2 + h^2))). Off to the side (the line clear of the
 * tube but on the hole's side) the allowed side is still the hole's: no
 * wrap when the line passes outside the ring (quadrant +x of the cylinder). */
static void test_torus_through_hole(void **state)
{
    (void)state;
    const double R = 0.1, r = 0.02, d = 0.012, h = 0.05, rho = hypot(d, h);
    rig t;
    rig_init(&t, 2, 1);
    torus(&t, 0, r, R);
    const double w[3] = {0.2, -0.4, 0.7};
    rotation(w, t.pose[0].R);
    t.pose[0].p[0] = 0.3;
    const double s0[3] = {R - d, 0.0, h}, s1[3] = {R - d, 0.0, -h};
    pose_apply(&t.pose[0], s0, t.points);
    pose_apply(&t.pose[0], s1, t.points + 3);
    solve_ok(&t);
    assert_int_equal(t.contact[0], 1);
    assert_near(t.sol.length,
                2.0 * sqrt(rho * rho - r * r) + r * (2.0 * atan2(h, d) - 2.0 * acos(r / rho)),
                1e-14);
    check_equilibrium(&t);
    /* the drawn arc lies on the tube: distance r from the ring point (R, 0, 0) */
    const double ring_point_s[3] = {R, 0.0, 0.0};
    double ring_point[3];
    pose_apply(&t.pose[0], ring_point_s, ring_point);
    for (int k = 1; k + 1 < t.sol.n_polyline; ++k)
        assert_near(dist(t.polyline + 3 * k, ring_point), r, 1e-14);
    /* outside the ring, beyond the tube: the cylinder's allowed side is the
     * hole's, the ends are both on the other side: OpenSim wraps round it */
    const double o0[3] = {R + 0.03, 0.0, h}, o1[3] = {R + 0.03, 0.0, -h};
    pose_apply(&t.pose[0], o0, t.points);
    pose_apply(&t.pose[0], o1, t.points + 3);
    solve_ok(&t);
    assert_int_equal(t.contact[0], 1);
    const double rho2 = hypot(0.03, h);
    assert_near(t.sol.length,
                2.0 * sqrt(rho2 * rho2 - r * r) +
                    r * (2.0 * PI - 2.0 * atan2(h, 0.03) - 2.0 * acos(r / rho2)),
                1e-13);
}

/* The cylinder turns about the torus axis with the segment's ring point:
 * with that turn's share, the forces are -dl/dx. */
static void test_torus_gradient(void **state)
{
    (void)state;
    fd_stats st = {0};
    for (int trial = 0; trial < 150; ++trial) {
        rig r;
        rig_init(&r, 2, 1);
        const double R = uniform(0.05, 0.1), tube = uniform(0.01, 0.03);
        torus(&r, 0, tube, R);
        const double c[3] = {0.0, 0.0, 0.0};
        random_pose(&r.pose[0], c);
        /* through the hole near the ring, at an angle */
        const double phi = uniform(-PI, PI), d = uniform(-0.8, 0.8) * tube;
        const double s0[3] = {(R - d) * cos(phi) + uniform(-0.01, 0.01),
                              (R - d) * sin(phi) + uniform(-0.01, 0.01), uniform(0.04, 0.08)};
        const double s1[3] = {(R - d) * cos(phi) + uniform(-0.01, 0.01),
                              (R - d) * sin(phi) + uniform(-0.01, 0.01), -uniform(0.04, 0.08)};
        pose_apply(&r.pose[0], s0, r.points);
        pose_apply(&r.pose[0], s1, r.points + 3);
        solve_ok(&r);
        check_equilibrium(&r);
        fd_check(&r, &st);
    }
    report_fd("torus", &st);
    assert_true(st.wrapped >= 100);
    assert_below(st.worst, 1e-8);
}

/* --------------------------------------------------------- quadrants */

/* Cylinder r = 1 at the origin, P0 = (-2, -0.5), P1 = (2, -0.5): the line
 * y = -0.5 pierces the circle. Unconstrained the path goes under (-y):
 * l = 2 sqrt(3.25) + (pi - 2 atan(1/4) - 2 acos(1/sqrt(4.25))). With
 * quadrant +y both ends are on the forbidden side and OpenSim wraps round
 * the allowed side: arc pi + 2 atan(1/4) - 2 acos(1/sqrt(4.25)). */
static void test_quadrant_cylinder(void **state)
{
    (void)state;
    const double tangent = sqrt(3.25), alpha = acos(1.0 / sqrt(4.25)), beta = atan(0.25);
    rig r;
    rig_init(&r, 2, 1);
    cylinder(&r, 0, 1.0, 4.0);
    set_point(&r, 0, -2.0, -0.5, 0.0);
    set_point(&r, 1, 2.0, -0.5, 0.0);
    solve_ok(&r);
    assert_int_equal(r.contact[0], 1);
    assert_near(r.sol.length, 2.0 * tangent + PI - 2.0 * beta - 2.0 * alpha, 1e-14);
    assert_true(r.polyline[3 * (1 + TLBF_WRAP_ARC_SAMPLES / 2) + 1] < 0.0); /* under */

    r.surf[0].quadrant_axis = 1;
    r.surf[0].quadrant_sign = 1;
    solve_ok(&r);
    assert_int_equal(r.contact[0], 1);
    assert_near(r.sol.length, 2.0 * tangent + PI + 2.0 * beta - 2.0 * alpha, 1e-14);
    assert_near(r.polyline[3 * (1 + TLBF_WRAP_ARC_SAMPLES / 2) + 1], 1.0, 1e-2); /* over the top */

    /* quadrant -y agrees with the unconstrained (shorter) way */
    r.surf[0].quadrant_sign = -1;
    solve_ok(&r);
    assert_near(r.sol.length, 2.0 * tangent + PI - 2.0 * beta - 2.0 * alpha, 1e-14);

    /* Ends on opposite sides, the line clear of the cylinder but closest on
     * the forbidden side: OpenSim's possible wrap, round the +y side.
     * P0 = (-3, 0.1), P1 = (0.5, -3): clockwise from atan2(0.1, -3) down
     * to atan2(-3, 0.5), less the two tangent angles. */
    r.surf[0].quadrant_sign = 1;
    set_point(&r, 0, -3.0, 0.1, 0.0);
    set_point(&r, 1, 0.5, -3.0, 0.0);
    solve_ok(&r);
    const double rho0 = hypot(-3.0, 0.1), rho1 = hypot(0.5, -3.0);
    const double travel = atan2(0.1, -3.0) - atan2(-3.0, 0.5);
    const double arc = travel - acos(1.0 / rho0) - acos(1.0 / rho1);
    assert_int_equal(r.contact[0], 1);
    assert_near(r.sol.length, sqrt(rho0 * rho0 - 1) + sqrt(rho1 * rho1 - 1) + arc, 1e-13);
    /* the same ends with the allowed side -y: the straight line */
    r.surf[0].quadrant_sign = -1;
    solve_ok(&r);
    assert_int_equal(r.contact[0], 0);
    assert_near(r.sol.length, hypot(3.5, 3.1), 1e-15);
}

/* A sphere wraps only where the segment pierces it; the quadrant picks the
 * side of the great circle. P0 = (-2, -0.5, 0), P1 = (2, -0.5, 0), r = 1,
 * quadrant +y: over the top, as the cylinder's cross-section above; lifted
 * to y = -1.5 (clear of the sphere) no wrap at all, unlike the cylinder. */
static void test_quadrant_sphere(void **state)
{
    (void)state;
    const double tangent = sqrt(3.25), alpha = acos(1.0 / sqrt(4.25)), beta = atan(0.25);
    rig r;
    rig_init(&r, 2, 1);
    sphere(&r, 0, 1.0);
    r.surf[0].quadrant_axis = 1;
    r.surf[0].quadrant_sign = 1;
    set_point(&r, 0, -2.0, -0.5, 0.0);
    set_point(&r, 1, 2.0, -0.5, 0.0);
    solve_ok(&r);
    assert_near(r.sol.length, 2.0 * tangent + PI + 2.0 * beta - 2.0 * alpha, 1e-14);
    set_point(&r, 0, -2.0, -1.5, 0.0);
    set_point(&r, 1, 2.0, -1.5, 0.0);
    solve_ok(&r);
    assert_int_equal(r.contact[0], 0);
    assert_near(r.sol.length, 4.0, 1e-15);
    cylinder(&r, 0, 1.0, 4.0);
    solve_ok(&r);
    assert_int_equal(r.contact[0], 1);
    /* round the +y side: travel pi + 2 atan(1.5/2), tangent angles acos(1/2.5) */
    assert_near(r.sol.length,
                2.0 * sqrt(6.25 - 1.0) + PI + 2.0 * atan(0.75) - 2.0 * acos(1.0 / 2.5), 1e-14);
}

/* ------------------------------------------------------- ranges, inside */

/* P0 -> V -> P1 where only P0 -> V pierces the cylinder: the whole-path
 * range wraps it; a range of points 1..2 leaves it straight; the length
 * then is the polyline's. */
static void test_point_range(void **state)
{
    (void)state;
    rig r;
    rig_init(&r, 3, 1);
    cylinder(&r, 0, 0.5, 4.0);
    set_point(&r, 0, -2.0, 0.0, 0.0);
    set_point(&r, 1, 2.0, 0.2, 0.0);
    set_point(&r, 2, 2.0, 3.0, 0.0);
    const double straight = dist(r.points, r.points + 3) + dist(r.points + 3, r.points + 6);
    solve_ok(&r);
    assert_int_equal(r.contact[0], 1);
    assert_true(r.sol.length > straight);
    r.wraps[0].first_point = 1;
    r.wraps[0].last_point = 2;
    solve_ok(&r);
    assert_int_equal(r.contact[0], 0);
    assert_near(r.sol.length, straight, 1e-15);
    /* the middle point inactive (a conditional point): range 1..2 now
     * starts at listed point 2 and holds one point, so no segment at all */
    r.in.n_active = 2;
    r.active[1] = 2;
    set_point(&r, 1, 2.0, 3.0, 0.0);
    solve_ok(&r);
    assert_int_equal(r.contact[0], 0);
    assert_near(r.sol.length, dist(r.points, r.points + 3), 1e-15);
    /* range 0..2 over the two active points: wraps if the segment pierces */
    r.wraps[0].first_point = 0;
    set_point(&r, 1, 2.0, 0.1, 0.0);
    solve_ok(&r);
    assert_int_equal(r.contact[0], 1);
}

/* OpenSim: an end inside the surface means no wrap on that segment (the
 * straight line), never a negative or NaN wrap. */
static void test_point_inside(void **state)
{
    (void)state;
    rig r;
    rig_init(&r, 2, 1);
    sphere(&r, 0, 1.0);
    set_point(&r, 0, 0.5, 0.1, 0.0);
    set_point(&r, 1, 3.0, 0.0, 0.0);
    solve_ok(&r);
    assert_int_equal(r.contact[0], 0);
    assert_near(r.sol.length, dist(r.points, r.points + 3), 1e-15);
    cylinder(&r, 0, 1.0, 1.0);
    solve_ok(&r);
    assert_int_equal(r.contact[0], 0);
    assert_near(r.sol.length, dist(r.points, r.points + 3), 1e-15);
}

/* A cylinder's length: no wrap when both tangent points lie beyond its ends. */
static void test_cylinder_ends(void **state)
{
    (void)state;
    rig r;
    rig_init(&r, 2, 1);
    cylinder(&r, 0, 1.0, 1.0);
    set_point(&r, 0, -2.0, -0.5, 2.0);
    set_point(&r, 1, 2.0, -0.5, 2.0);
    solve_ok(&r);
    assert_int_equal(r.contact[0], 0);
    assert_near(r.sol.length, 4.0, 1e-15);
    set_point(&r, 0, -2.0, -0.5, 0.3);
    set_point(&r, 1, 2.0, -0.5, 0.3);
    solve_ok(&r);
    assert_int_equal(r.contact[0], 1);
}

/* ------------------------------------------------------------- errors */

static void expect_error(rig *r, int code, const char *text)
{
    tlbf_error err = {0};
    assert_int_equal(rig_solve(r, &err), code);
    if (!strstr(err.message, text)) fail_msg("message '%s' lacks '%s'", err.message, text);
}

static void test_errors(void **state)
{
    (void)state;
    rig r;
    rig_init(&r, 2, 1);
    sphere(&r, 0, 0.0);
    set_point(&r, 0, -2.0, 0.0, 0.0);
    set_point(&r, 1, 2.0, 0.1, 0.0);
    expect_error(&r, TLBF_EINVAL,
                 "path 'test_muscle': wrap surface 'wrap_a': its radius must be positive and "
                 "finite (got 0)");
    cylinder(&r, 0, 0.5, -1.0);
    expect_error(&r, TLBF_EINVAL, "wrap surface 'wrap_a': its radius and length must be positive");
    sphere(&r, 0, NAN);
    expect_error(&r, TLBF_EINVAL, "its radius must be positive and finite (got nan)");
    sphere(&r, 0, 0.5);
    r.points[4] = NAN;
    expect_error(&r, TLBF_ENUMERIC,
                 "path 'test_muscle': active point 1 (listed point 1) is not finite (NaN or Inf)");
    r.points[4] = 0.1;
    r.pose[0].R[0] = 2.0;
    expect_error(&r, TLBF_EINVAL, "wrap surface 'wrap_a': its pose's R is not a rotation");
    r.pose[0].R[0] = INFINITY;
    expect_error(&r, TLBF_ENUMERIC, "wrap surface 'wrap_a': its pose is not finite");
    pose_identity(&r.pose[0]);
    r.surf[0].quadrant_axis = 1;
    r.surf[0].quadrant_sign = 0;
    expect_error(&r, TLBF_EINVAL, "quadrant axis 1 sign 0 is not one of all, x, y, z");
    r.surf[0].quadrant_axis = -1;
    r.active[1] = 0;
    expect_error(&r, TLBF_EINVAL, "active point 1 has listed index 0 (must increase");
    r.active[1] = 1;
    r.wraps[0].first_point = 1;
    r.wraps[0].last_point = 0;
    expect_error(&r, TLBF_EINVAL, "wrap surface 'wrap_a': point range 1..0 is not within");
    r.wraps[0].first_point = r.wraps[0].last_point = -1;
    r.surf[0].type = TLBF_WRAP_ELLIPSOID;
    r.surf[0].radii[0] = r.surf[0].radii[1] = r.surf[0].radii[2] = 0.5;
    r.surf[0].method = (tlbf_wrap_method)7;
    expect_error(&r, TLBF_EINVAL,
                 "wrap surface 'wrap_a': method 7 is not hybrid, midpoint or axial");
    r.surf[0].method = TLBF_WRAP_METHOD_HYBRID;
    r.surf[0].radii[1] = -0.5;
    expect_error(&r, TLBF_EINVAL, "its semi-axes must be positive and finite (got -0.5)");
    r.surf[0].type = TLBF_WRAP_TORUS;
    r.surf[0].inner_radius = 0.0;
    r.surf[0].outer_radius = 0.2;
    expect_error(&r, TLBF_EINVAL, "its inner and outer radius must be positive");
    sphere(&r, 0, 0.5);
    r.sol.max_polyline = 3;
    expect_error(&r, TLBF_EINVAL, "the polyline needs more than 3 points");
    r.sol.max_polyline = TLBF_WRAP_POLYLINE_MAX(2, 1);
    r.in.n_active = 1;
    expect_error(&r, TLBF_EINVAL, "path 'test_muscle': 1 active points of 2 listed");
}

/* ------------------------------------------------------------- timing */

static double solve_ns(rig *r, int reps)
{
    struct timespec t0, t1;
    r->sol.polyline = NULL;
    tlbf_error err;
    double sink = 0.0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (int i = 0; i < reps; ++i) {
        r->points[0] = -2.0 + 1e-9 * (i % 7);
        if (rig_solve(r, &err)) fail_msg("%s", err.message);
        sink += r->sol.length;
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    assert_true(sink > 0.0);
    return ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec)) / reps;
}

/* Cost per solve of a wrapped two-point path: a figure for the lead (the
 * benchmark proper is benchmarks/paths); the bound only catches a
 * pathological slowdown (a pass loop that runs away, say). */
static void test_cost_per_solve(void **state)
{
    (void)state;
    rig r;
    rig_init(&r, 2, 1);
    set_point(&r, 0, -2.0, -0.5, 0.1);
    set_point(&r, 1, 2.0, -0.4, 0.3);
    sphere(&r, 0, 1.0);
    const double ns_sphere = solve_ns(&r, 200000);
    assert_int_equal(r.contact[0], 1);
    cylinder(&r, 0, 1.0, 4.0);
    const double ns_cylinder = solve_ns(&r, 200000);
    assert_int_equal(r.contact[0], 1);
    rig_init(&r, 2, 0);
    set_point(&r, 0, -2.0, -0.5, 0.1);
    set_point(&r, 1, 2.0, -0.4, 0.3);
    const double ns_straight = solve_ns(&r, 200000);
    printf("  cost per solve: sphere %.0f ns, cylinder %.0f ns, straight %.0f ns\n", ns_sphere,
           ns_cylinder, ns_straight);
    /* ~1 us unloaded in a release build; sanitizer builds on a machine
     * shared by many run 20-30x slower, so the bound is far above that */
    assert_below(ns_sphere, 500000.0);
    assert_below(ns_cylinder, 500000.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cylinder_joint_axis_planar),
        cmocka_unit_test(test_cylinder_joint_axis_helix),
        cmocka_unit_test(test_cylinder_touchdown_position),
        cmocka_unit_test(test_sphere_great_circle),
        cmocka_unit_test(test_fd_sphere),
        cmocka_unit_test(test_fd_cylinder),
        cmocka_unit_test(test_fd_two_wraps),
        cmocka_unit_test(test_fd_chained_wraps),
        cmocka_unit_test(test_ellipsoid_equal_axes_is_sphere),
        cmocka_unit_test(test_ellipsoid_symmetry_plane),
        cmocka_unit_test(test_ellipsoid_gradient),
        cmocka_unit_test(test_torus_through_hole),
        cmocka_unit_test(test_torus_gradient),
        cmocka_unit_test(test_quadrant_cylinder),
        cmocka_unit_test(test_quadrant_sphere),
        cmocka_unit_test(test_point_range),
        cmocka_unit_test(test_point_inside),
        cmocka_unit_test(test_cylinder_ends),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_cost_per_solve),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
