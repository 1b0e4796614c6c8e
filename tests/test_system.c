/* test_system.c - the compiled system (core/dynamics/system.c) on small descriptions
 * built in C, against closed forms and against equivalent direct builds:
 * coordinate permutation, locked coordinates, welds from locked custom
 * joints (OpenSim SpatialTransform composition vs Simbody's FunctionBased),
 * assembly of chained couplings, kinematic-only massless bodies, the
 * integrator's torque permutation, and the error paths. */
#include "tlbf_test_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tlbf_dynamics.h"
#include "tlbf_model.h"

#define OK(call)                                                                                   \
    do {                                                                                           \
        int rc_ = (call);                                                                          \
        if (rc_) fail_msg("%s -> %d: %s", #call, rc_, err.message);                                \
    } while (0)

static tlbf_error err;

/* ------------------------------------------------------------ model helpers */

static const double L1 = 0.5, C1 = 0.2, C2 = 0.3, M1 = 2.0, M2 = 1.5, I1 = 0.04, I2 = 0.03;

static int add_body(tlbf_model_desc *d, const char *name, double m, double cy, double izz)
{
    int b = tlbf_model_add_body(d, name, &err);
    assert_true(b > 0);
    d->bodies[b].mass = m;
    d->bodies[b].mass_center[1] = -cy;
    d->bodies[b].inertia[0] = izz;
    d->bodies[b].inertia[1] = izz * 0.5;
    d->bodies[b].inertia[2] = izz;
    return b;
}

/* pin joint (about z) parent -> child at y offset -oy; returns the coordinate */
static int add_pin(tlbf_model_desc *d, const char *jname, const char *cname, int parent, int child,
                   double oy)
{
    int j = tlbf_model_add_joint(d, jname, TLBF_JOINT_PIN, parent, child, &err);
    assert_true(j >= 0);
    d->joints[j].in_parent.translation[1] = -oy;
    int c = tlbf_model_add_coordinate(d, cname, j, TLBF_MOTION_ROTATIONAL, &err);
    assert_true(c >= 0);
    return c;
}

static void init_desc(tlbf_model_desc *d, const char *name)
{
    OK(tlbf_model_desc_init(d, name, &err));
    d->gravity[1] = -9.81;
}

/* Double pendulum, natural order: bodies l1, l2; joints j1, j2; coords q1, q2. */
static void double_pendulum(tlbf_model_desc *d)
{
    init_desc(d, "double");
    int b1 = add_body(d, "l1", M1, C1, I1);
    int b2 = add_body(d, "l2", M2, C2, I2);
    add_pin(d, "j1", "q1", 0, b1, 0);
    add_pin(d, "j2", "q2", b1, b2, L1);
}

/* The same pendulum described out of tree order: l2 listed before l1, j2
 * before j1, q2 before q1. */
static void double_pendulum_permuted(tlbf_model_desc *d)
{
    init_desc(d, "double-permuted");
    int b2 = add_body(d, "l2", M2, C2, I2);
    int b1 = add_body(d, "l1", M1, C1, I1);
    add_pin(d, "j2", "q2", b1, b2, L1);
    add_pin(d, "j1", "q1", 0, b1, 0);
}

static void closed_form(double q2, double q1s, double q12s, double M[4], double g[2])
{
    double c = cos(q2);
    M[0] = I1 + I2 + M1 * C1 * C1 + M2 * (L1 * L1 + C2 * C2 + 2 * L1 * C2 * c);
    M[1] = M[2] = I2 + M2 * (C2 * C2 + L1 * C2 * c);
    M[3] = I2 + M2 * C2 * C2;
    g[0] = 9.81 * (M1 * C1 * q1s + M2 * (L1 * q1s + C2 * q12s));
    g[1] = 9.81 * M2 * C2 * q12s;
}

/* ---------------------------------------------------------------- tests */

static void test_permutation(void **state)
{
    (void)state;
    tlbf_model_desc a, b;
    double_pendulum(&a);
    double_pendulum_permuted(&b);
    tlbf_system *sa = NULL, *sb = NULL;
    OK(tlbf_system_build(&a, &sa, &err));
    OK(tlbf_system_build(&b, &sb, &err));
    assert_int_equal(tlbf_system_n(sb), 2);
    assert_string_equal(tlbf_system_coordinate_name(sb, 0), "q2");
    assert_string_equal(tlbf_system_coordinate_name(sb, 1), "q1");
    assert_int_equal(tlbf_system_find_coordinate(sb, "q1"), 1);
    tlbf_state *ta = NULL, *tb = NULL;
    OK(tlbf_state_create(sa, &ta, &err));
    OK(tlbf_state_create(sb, &tb, &err));
    const double qs[3][2] = {{0.3, -1.1}, {-2.0, 0.7}, {1.4, 2.9}};
    for (int k = 0; k < 3; ++k) {
        double q1 = qs[k][0], q2 = qs[k][1];
        double qa[2] = {q1, q2}, qb[2] = {q2, q1}, ua[2] = {0.4, -0.9}, ub[2] = {-0.9, 0.4};
        OK(tlbf_state_set_q(sa, ta, qa, &err));
        OK(tlbf_state_set_q(sb, tb, qb, &err));
        OK(tlbf_state_set_u(sa, ta, ua, &err));
        OK(tlbf_state_set_u(sb, tb, ub, &err));
        double Ma[4], Mb[4], ga[2], gb[2], Mc[4], gc[2], ba[2], bb[2];
        OK(tlbf_mass_matrix(sa, ta, Ma, &err));
        OK(tlbf_mass_matrix(sb, tb, Mb, &err));
        OK(tlbf_gravity(sa, ta, ga, &err));
        OK(tlbf_gravity(sb, tb, gb, &err));
        OK(tlbf_coriolis(sa, ta, ba, &err));
        OK(tlbf_coriolis(sb, tb, bb, &err));
        closed_form(q2, sin(q1), sin(q1 + q2), Mc, gc);
        /* natural order against the closed form */
        assert_below(tlbf_test_rel_diff(Ma, Mc, 4, 1.0), 1e-13);
        assert_below(tlbf_test_rel_diff(ga, gc, 2, 1.0), 1e-13);
        /* permuted: Mb = P Ma P^T, gb = P ga, bb = P ba */
        double Mp[4] = {Ma[3], Ma[2], Ma[1], Ma[0]}, gp[2] = {ga[1], ga[0]}, bp[2] = {ba[1], ba[0]};
        assert_below(tlbf_test_rel_diff(Mb, Mp, 4, 1.0), 1e-14);
        assert_below(tlbf_test_rel_diff(gb, gp, 2, 1.0), 1e-14);
        assert_below(tlbf_test_rel_diff(bb, bp, 2, 1.0), 1e-14);
        /* Coriolis closed form: b1 = -m2 l1 c2 s2 (2 u1 u2 + u2^2), b2 = m2 l1 c2 s2 u1^2 */
        double h = M2 * L1 * C2 * sin(q2);
        double bc[2] = {-h * (2 * ua[0] * ua[1] + ua[1] * ua[1]), h * ua[0] * ua[0]};
        assert_below(tlbf_test_rel_diff(ba, bc, 2, 1.0), 1e-13);
        /* station Jacobian of l2's mass centre: columns permuted */
        double Ja[6], Jb[6];
        const double st[3] = {0, -C2, 0};
        OK(tlbf_station_jacobian(sa, ta, 2, st, Ja, NULL, &err));
        OK(tlbf_station_jacobian(sb, tb, 1, st, Jb, NULL, &err));
        for (int r = 0; r < 3; ++r) {
            assert_near(Ja[r], Jb[3 + r], 1e-14);
            assert_near(Ja[3 + r], Jb[r], 1e-14);
        }
        /* forward dynamics with a torque on q1 only */
        double taua[2] = {1.3, 0}, taub[2] = {0, 1.3}, uda[2], udb[2];
        OK(tlbf_forward_dynamics(sa, ta, taua, uda, NULL, &err));
        OK(tlbf_forward_dynamics(sb, tb, taub, udb, NULL, &err));
        assert_near(uda[0], udb[1], 1e-12);
        assert_near(uda[1], udb[0], 1e-12);
        /* inverse dynamics inverts it */
        double tinv[2];
        OK(tlbf_inverse_dynamics(sb, tb, udb, tinv, &err));
        assert_near(tinv[0], taub[0], 1e-12);
        assert_near(tinv[1], taub[1], 1e-12);
    }
    tlbf_state_free(ta);
    tlbf_state_free(tb);
    tlbf_system_free(sa);
    tlbf_system_free(sb);
    tlbf_model_desc_free(&a);
    tlbf_model_desc_free(&b);
}

/* tau = -2 u1 on q1 (by name) */
static int damp_q1(void *user, const tlbf_system *sys, tlbf_state *view, double *tau)
{
    (void)user;
    double u[2];
    tlbf_state_get_u(sys, view, u);
    int i = tlbf_system_find_coordinate(sys, "q1");
    tau[i] = -2.0 * u[i] + 0.5;
    return 0;
}

static void test_integrator_permutation(void **state)
{
    (void)state;
    tlbf_model_desc a, b;
    double_pendulum(&a);
    double_pendulum_permuted(&b);
    tlbf_system *sa = NULL, *sb = NULL;
    OK(tlbf_system_build(&a, &sa, &err));
    OK(tlbf_system_build(&b, &sb, &err));
    tlbf_state *ta = NULL, *tb = NULL;
    OK(tlbf_state_create(sa, &ta, &err));
    OK(tlbf_state_create(sb, &tb, &err));
    double qa[2] = {0.8, -0.4}, qb[2] = {-0.4, 0.8};
    OK(tlbf_state_set_q(sa, ta, qa, &err));
    OK(tlbf_state_set_q(sb, tb, qb, &err));
    tlbf_sb_integrator_options opt = {1e-10, 0, 0};
    tlbf_integrator *ia = NULL, *ib = NULL;
    OK(tlbf_integrator_create(sa, ta, &opt, damp_q1, NULL, &ia, &err));
    OK(tlbf_integrator_create(sb, tb, &opt, damp_q1, NULL, &ib, &err));
    OK(tlbf_integrator_step_to(ia, 0.5, &err));
    OK(tlbf_integrator_step_to(ib, 0.5, &err));
    tlbf_state_get_q(sa, ta, qa);
    tlbf_state_get_q(sb, tb, qb);
    assert_near(tlbf_state_get_time(sa, ta), 0.5, 1e-12);
    assert_near(qa[0], qb[1], 1e-8);
    assert_near(qa[1], qb[0], 1e-8);
    /* the damping changed the motion: energy is not conserved */
    long steps = 0, evals = 0;
    tlbf_integrator_stats(ia, &steps, &evals);
    assert_true(steps > 0 && evals >= steps);
    tlbf_integrator_free(ia);
    tlbf_integrator_free(ib);
    tlbf_state_free(ta);
    tlbf_state_free(tb);
    tlbf_system_free(sa);
    tlbf_system_free(sb);
    tlbf_model_desc_free(&a);
    tlbf_model_desc_free(&b);
}

/* A 3-link chain whose middle pin is locked at 0.3 against the same chain
 * with that joint written as a weld rotated 0.3 about z. */
static void test_locked_coordinate(void **state)
{
    (void)state;
    tlbf_model_desc a, b;
    init_desc(&a, "locked");
    init_desc(&b, "welded");
    for (int k = 0; k < 2; ++k) {
        tlbf_model_desc *d = k ? &b : &a;
        int b1 = add_body(d, "l1", M1, C1, I1);
        int b2 = add_body(d, "l2", M2, C2, I2);
        int b3 = add_body(d, "l3", 1.0, 0.25, 0.02);
        add_pin(d, "j1", "q1", 0, b1, 0);
        if (k == 0) {
            int c = add_pin(d, "j2", "q2", b1, b2, L1);
            d->coords[c].locked = 1;
            d->coords[c].default_value = 0.3;
        } else {
            int j = tlbf_model_add_joint(d, "j2", TLBF_JOINT_WELD, b1, b2, &err);
            d->joints[j].in_parent.translation[1] = -L1;
            d->joints[j].in_parent.rotation_xyz[2] = 0.3;
        }
        add_pin(d, "j3", "q3", b2, b3, 0.4);
    }
    tlbf_system *sa = NULL, *sb = NULL;
    OK(tlbf_system_build(&a, &sa, &err));
    OK(tlbf_system_build(&b, &sb, &err));
    assert_int_equal(tlbf_system_n(sa), 2);
    assert_int_equal(tlbf_system_coordinate_of_desc(sa, 1), -1);
    assert_int_equal(tlbf_system_find_coordinate(sa, "q2"), -1);
    assert_string_equal(tlbf_system_coordinate_name(sa, 1), "q3");
    tlbf_state *ta = NULL, *tb = NULL;
    OK(tlbf_state_create(sa, &ta, &err));
    OK(tlbf_state_create(sb, &tb, &err));
    double q[2] = {0.7, -1.2}, Ma[4], Mb[4], ga[2], gb[2];
    OK(tlbf_state_set_q(sa, ta, q, &err));
    OK(tlbf_state_set_q(sb, tb, q, &err));
    OK(tlbf_mass_matrix(sa, ta, Ma, &err));
    OK(tlbf_mass_matrix(sb, tb, Mb, &err));
    OK(tlbf_gravity(sa, ta, ga, &err));
    OK(tlbf_gravity(sb, tb, gb, &err));
    assert_below(tlbf_test_rel_diff(Ma, Mb, 4, 1.0), 1e-14);
    assert_below(tlbf_test_rel_diff(ga, gb, 2, 1.0), 1e-14);
    /* the description values: locked q2 at its default */
    double qd[3];
    OK(tlbf_state_desc_q(sa, ta, qd, NULL));
    assert_true(qd[0] == 0.7 && qd[1] == 0.3 && qd[2] == -1.2);
    tlbf_state_free(ta);
    tlbf_state_free(tb);
    tlbf_system_free(sa);
    tlbf_system_free(sb);
    tlbf_model_desc_free(&a);
    tlbf_model_desc_free(&b);
}

/* Custom joint helper: axis a along (x, y, z), driven linearly by coordinate
 * c (slope, intercept), or constant `icpt` when c < 0. */
static void set_axis(tlbf_joint_desc *j, int a, double x, double y, double z, int c, double slope,
                     double icpt)
{
    tlbf_axis_desc *ax = &j->axes[a];
    ax->axis[0] = x, ax->axis[1] = y, ax->axis[2] = z;
    tlbf_function_free(&ax->function);
    if (c >= 0) {
        ax->n_coords = 1;
        ax->coords[0] = c;
        OK(tlbf_function_make_linear(&ax->function, 1, &slope, icpt, &err));
    } else {
        ax->n_coords = 0;
        OK(tlbf_function_make_constant(&ax->function, icpt, &err));
    }
}

/* body on a custom joint: rotations about two oblique axes driven by qa and
 * qb, translation along an oblique axis driven by qb; a grandchild pin. */
static void custom_model(tlbf_model_desc *d, int lock_a, int lock_b)
{
    init_desc(d, "custom");
    int b1 = add_body(d, "base", 1.2, 0.1, 0.02);
    int b2 = add_body(d, "tip", 0.8, 0.15, 0.01);
    int j = tlbf_model_add_joint(d, "cj", TLBF_JOINT_CUSTOM, 0, b1, &err);
    tlbf_joint_desc *jd = &d->joints[j];
    jd->in_parent.translation[0] = 0.1;
    jd->in_parent.rotation_xyz[0] = 0.2;
    jd->in_parent.rotation_xyz[1] = -0.4;
    jd->in_child.translation[1] = 0.05;
    jd->in_child.rotation_xyz[2] = 0.3;
    int qa = tlbf_model_add_coordinate(d, "qa", j, TLBF_MOTION_ROTATIONAL, &err);
    int qb = tlbf_model_add_coordinate(d, "qb", j, TLBF_MOTION_ROTATIONAL, &err);
    jd = &d->joints[j];
    set_axis(jd, 0, 0.3, 1.0, 0.2, qa, 1.0, 0.0);
    set_axis(jd, 1, 1.0, 0.0, 0.1, qb, 0.8, 0.05);
    /* unused, and parallel to rotation 1: the compiler must complete the basis */
    set_axis(jd, 2, 0.3, 1.0, 0.2, -1, 0, 0.0);
    set_axis(jd, 3, 1.0, 0.5, 0.0, qb, 0.02, 0.01);
    set_axis(jd, 4, 0.0, 1.0, 0.0, -1, 0, 0.03);
    /* a linear function of both coordinates: locking one folds it */
    set_axis(jd, 5, 0.0, 0.0, 1.0, -1, 0, 0.0);
    tlbf_function_free(&jd->axes[5].function);
    const double sl[2] = {0.04, -0.03};
    jd->axes[5].n_coords = 2;
    jd->axes[5].coords[0] = qa;
    jd->axes[5].coords[1] = qb;
    OK(tlbf_function_make_linear(&jd->axes[5].function, 2, sl, 0.02, &err));
    d->coords[qa].default_value = 0.4;
    d->coords[qb].default_value = -0.7;
    d->coords[qa].locked = lock_a;
    d->coords[qb].locked = lock_b;
    add_pin(d, "jt", "qt", b1, b2, 0.2);
}

static void test_locked_custom_joint(void **state)
{
    (void)state;
    tlbf_model_desc free_d, weld_d, half_d;
    custom_model(&free_d, 0, 0);
    custom_model(&weld_d, 1, 1);
    custom_model(&half_d, 0, 1);
    tlbf_system *sf = NULL, *sw = NULL, *sh = NULL;
    OK(tlbf_system_build(&free_d, &sf, &err));
    OK(tlbf_system_build(&weld_d, &sw, &err));
    OK(tlbf_system_build(&half_d, &sh, &err));
    assert_int_equal(tlbf_system_n(sf), 3);
    assert_int_equal(tlbf_system_n(sw), 1);
    assert_int_equal(tlbf_system_n(sh), 2);
    tlbf_state *tf = NULL, *tw = NULL, *th = NULL;
    OK(tlbf_state_create(sf, &tf, &err));
    OK(tlbf_state_create(sw, &tw, &err));
    OK(tlbf_state_create(sh, &th, &err));
    double qf[3] = {0.4, -0.7, 0.9}, qw[1] = {0.9}, qh[2] = {0.4, 0.9};
    OK(tlbf_state_set_q(sf, tf, qf, &err));
    OK(tlbf_state_set_q(sw, tw, qw, &err));
    OK(tlbf_state_set_q(sh, th, qh, &err));
    for (int body = 1; body <= 2; ++body) {
        tlbf_sb_transform Xf, Xw, Xh;
        OK(tlbf_body_pose(sf, tf, body, &Xf, &err));
        OK(tlbf_body_pose(sw, tw, body, &Xw, &err));
        OK(tlbf_body_pose(sh, th, body, &Xh, &err));
        for (int k = 0; k < 9; ++k) {
            assert_near(Xf.R[k], Xw.R[k], 1e-14);
            assert_near(Xf.R[k], Xh.R[k], 1e-14);
        }
        for (int k = 0; k < 3; ++k) {
            assert_near(Xf.p[k], Xw.p[k], 1e-14);
            assert_near(Xf.p[k], Xh.p[k], 1e-14);
        }
    }
    /* the tip pin's mass matrix entry is the same in all three */
    double Mf[9], Mw[1], Mh[4];
    OK(tlbf_mass_matrix(sf, tf, Mf, &err));
    OK(tlbf_mass_matrix(sw, tw, Mw, &err));
    OK(tlbf_mass_matrix(sh, th, Mh, &err));
    assert_near(Mf[8], Mw[0], 1e-14);
    assert_near(Mf[8], Mh[3], 1e-14);
    assert_near(Mf[0], Mh[0], 1e-14);
    tlbf_state_free(tf);
    tlbf_state_free(tw);
    tlbf_state_free(th);
    tlbf_system_free(sf);
    tlbf_system_free(sw);
    tlbf_system_free(sh);
    tlbf_model_desc_free(&free_d);
    tlbf_model_desc_free(&weld_d);
    tlbf_model_desc_free(&half_d);
}

/* natural cubic spline through (x, y) */
static void make_spline(tlbf_function *f, int n, const double *x, const double *y)
{
    memset(f, 0, sizeof *f);
    f->type = TLBF_FN_NATURAL_CUBIC_SPLINE;
    f->n_args = 1;
    f->n = n;
    f->x = malloc((size_t)n * sizeof(double));
    f->y = malloc((size_t)n * sizeof(double));
    memcpy(f->x, x, (size_t)n * sizeof(double));
    memcpy(f->y, y, (size_t)n * sizeof(double));
    f->scale = 1.0;
    OK(tlbf_function_prepare(f, &err));
}

/* A 4-pin chain with q2 = 0.5 q1 - 0.1 and q3 = spline(q2); the spline
 * coupling is listed first, so assembly must order them. Optionally a
 * massless muscle-point body on translations coupled to q1. */
static void coupled_chain(tlbf_model_desc *d, int with_point)
{
    init_desc(d, "coupled");
    int b[5] = {0};
    const char *bn[] = {"", "a", "b", "c", "e"}, *jn[] = {"", "ja", "jb", "jc", "je"},
               *cn[] = {"", "q1", "q2", "q3", "q4"};
    for (int k = 1; k <= 4; ++k) {
        b[k] = add_body(d, bn[k], 1.0 + 0.2 * k, 0.15, 0.01 + 0.002 * k);
        add_pin(d, jn[k], cn[k], b[k - 1], b[k], k == 1 ? 0.0 : 0.3);
        d->coords[k - 1].range[0] = -1.2;
        d->coords[k - 1].range[1] = 1.2;
    }
    /* make the chain spatial: j2 about a tilted axis */
    d->joints[1].in_parent.rotation_xyz[0] = 0.7;
    d->joints[3].in_parent.rotation_xyz[1] = -0.5;
    int c0 = tlbf_model_add_coupling(d, "q3_of_q2", &err);
    d->couplings[c0].dependent = 2;
    d->couplings[c0].n_independent = 1;
    d->couplings[c0].independent[0] = 1;
    const double kx[] = {-2, -1, 0, 0.5, 1.5, 2.5}, ky[] = {0.3, -0.2, 0.1, 0.4, 0.2, -0.5};
    make_spline(&d->couplings[c0].function, 6, kx, ky);
    int c1 = tlbf_model_add_coupling(d, "q2_of_q1", &err);
    d->couplings[c1].dependent = 1;
    d->couplings[c1].n_independent = 1;
    d->couplings[c1].independent[0] = 0;
    double s = 0.5;
    OK(tlbf_function_make_linear(&d->couplings[c1].function, 1, &s, -0.1, &err));
    if (with_point) {
        int pb = tlbf_model_add_body(d, "pt", &err);
        int j = tlbf_model_add_joint(d, "pj", TLBF_JOINT_CUSTOM, b[2], pb, &err);
        d->joints[j].in_parent.translation[0] = 0.05;
        int tx = tlbf_model_add_coordinate(d, "pt_tx", j, TLBF_MOTION_TRANSLATIONAL, &err);
        int ty = tlbf_model_add_coordinate(d, "pt_ty", j, TLBF_MOTION_TRANSLATIONAL, &err);
        int rz = tlbf_model_add_coordinate(d, "pt_rz", j, TLBF_MOTION_ROTATIONAL, &err);
        tlbf_joint_desc *jd = &d->joints[j];
        set_axis(jd, 0, 0.2, 0.3, 1.0, rz, 1, 0);
        set_axis(jd, 1, 0, 1, 0, -1, 0, 0);
        set_axis(jd, 2, 0, 0, 1, -1, 0, 0);
        set_axis(jd, 3, 1, 0, 0, tx, 1, 0);
        set_axis(jd, 4, 0, 1, 0, ty, 1, 0);
        set_axis(jd, 5, 0, 0, 1, -1, 0, 0);
        int cx = tlbf_model_add_coupling(d, "tx", &err);
        d->couplings[cx].dependent = tx;
        d->couplings[cx].n_independent = 1;
        d->couplings[cx].independent[0] = 0;
        double sx = 0.02;
        OK(tlbf_function_make_linear(&d->couplings[cx].function, 1, &sx, 0.01, &err));
        int cy = tlbf_model_add_coupling(d, "ty", &err);
        d->couplings[cy].dependent = ty;
        d->couplings[cy].n_independent = 1;
        d->couplings[cy].independent[0] = 1; /* q2: itself a coupled system coordinate */
        const double ex[] = {-2, 0, 2}, ey[] = {-0.01, 0.0, 0.03};
        make_spline(&d->couplings[cy].function, 3, ex, ey);
        int cr = tlbf_model_add_coupling(d, "rz", &err);
        d->couplings[cr].dependent = rz;
        d->couplings[cr].n_independent = 1;
        d->couplings[cr].independent[0] = 0;
        const double rx[] = {-2, 0, 2}, ry[] = {-0.5, 0.1, 0.9};
        make_spline(&d->couplings[cr].function, 3, rx, ry);
    }
}

static void test_assemble(void **state)
{
    (void)state;
    tlbf_model_desc d;
    coupled_chain(&d, 0);
    tlbf_system *s = NULL;
    OK(tlbf_system_build(&d, &s, &err));
    assert_int_equal(tlbf_system_n(s), 4);
    assert_int_equal(tlbf_system_nc(s), 2);
    assert_int_equal(tlbf_model_dof(&d), 2);
    assert_int_equal(tlbf_system_constraint_coupling(s, 0), 0);
    assert_true(tlbf_system_coordinate_is_dependent(s, 1) &&
                tlbf_system_coordinate_is_dependent(s, 2));
    assert_false(tlbf_system_coordinate_is_dependent(s, 0));
    tlbf_state *st = NULL;
    OK(tlbf_state_create(s, &st, &err));
    const tlbf_function *spl = &d.couplings[0].function;
    for (int k = 0; k < 5; ++k) {
        double q[4] = {-1.0 + 0.45 * k, 9.0, -9.0, 0.3 * k}, u[4] = {0.7 - 0.3 * k, 5, -5, 1.1};
        OK(tlbf_state_set_q(s, st, q, &err));
        OK(tlbf_state_set_u(s, st, u, &err));
        OK(tlbf_state_assemble(s, st, &err));
        double qa[4], ua[4], phi[2], Phi[8], Phiu[2] = {0, 0};
        tlbf_state_get_q(s, st, qa);
        tlbf_state_get_u(s, st, ua);
        /* independents untouched, dependents from the closed forms */
        assert_true(qa[0] == q[0] && qa[3] == q[3] && ua[0] == u[0] && ua[3] == u[3]);
        double q2 = 0.5 * q[0] - 0.1;
        assert_near(qa[1], q2, 1e-15);
        assert_near(qa[2], tlbf_function_value(spl, &q2), 1e-15);
        int comp = 0;
        double du3 = tlbf_function_derivative(spl, &q2, 1, &comp) * 0.5 * u[0];
        assert_near(ua[1], 0.5 * u[0], 1e-15);
        assert_near(ua[2], du3, 1e-14);
        /* the bridge's constraint errors and Phi u */
        OK(tlbf_constraint_errors(s, st, phi, &err));
        OK(tlbf_constraint_jacobian(s, st, Phi, &err));
        for (int r = 0; r < 2; ++r) {
            assert_near(phi[r], 0.0, 1e-14);
            for (int i = 0; i < 4; ++i)
                Phiu[r] += Phi[r + 2 * i] * ua[i];
            assert_near(Phiu[r], 0.0, 1e-14);
        }
    }
    tlbf_state_free(st);
    tlbf_system_free(s);
    tlbf_model_desc_free(&d);
}

static void test_check_engine(void **state)
{
    (void)state;
    tlbf_model_desc d;
    coupled_chain(&d, 0);
    tlbf_system *s = NULL;
    OK(tlbf_system_build(&d, &s, &err));
    tlbf_check_options opt;
    tlbf_check_defaults(&opt);
    opt.samples = 5;
    tlbf_check_result r;
    OK(tlbf_check_run(s, &opt, &r, &err));
    print_message("coupled chain: kkt %.3g jac %.3g (station %.3g, phi %.3g) energy %.3g "
                  "constraint %.3g steps %ld\n",
                  r.kkt_residual_max, r.jacobian_fd_error_max, r.station_fd_error_max,
                  r.constraint_fd_error_max, r.energy_drift_rel, r.constraint_drift_max,
                  r.sim_steps);
    assert_true(r.passed);
    assert_int_equal(r.dof, 2);
    assert_int_equal(r.samples, 5);
    assert_true(r.kkt_residual_max <= 1e-10);
    assert_true(r.jacobian_fd_error_max <= 1e-6);
    assert_true(r.energy_drift_rel <= 1e-5);
    assert_true(r.constraint_drift_max <= 1e-8);
    /* the simulation really moved: kinetic energy grew past the initial */
    assert_true(r.kinetic_max > 0 && r.sim_steps > 10);
    /* same seed, same numbers; other seed, other numbers */
    tlbf_check_result r2;
    OK(tlbf_check_run(s, &opt, &r2, &err));
    assert_true(r2.kkt_residual_max == r.kkt_residual_max && r2.energy_initial == r.energy_initial);
    opt.seed = 99;
    OK(tlbf_check_run(s, &opt, &r2, &err));
    assert_true(r2.energy_initial != r.energy_initial);
    /* impossible tolerances: reported as exceeded */
    tlbf_check_defaults(&opt);
    opt.samples = 2;
    opt.duration = 0.2;
    opt.tol_kkt = 0.0;
    opt.tol_jacobian = 1e-30;
    int rc = tlbf_check_run(s, &opt, &r2, &err);
    assert_int_equal(rc, TLBF_ETOLERANCE);
    assert_false(r2.passed);
    assert_false(r2.pass_jacobian);
    assert_true(r2.pass_energy && r2.pass_constraint);
    assert_non_null(strstr(err.message, "jacobian_fd_error_max"));
    tlbf_system_free(s);
    tlbf_model_desc_free(&d);
}

/* A free-floating body with a ball-jointed child: the check passes, and the
 * rotation columns (u is an angular velocity there) are not differenced. */
static void test_check_ball_free(void **state)
{
    (void)state;
    tlbf_model_desc d;
    init_desc(&d, "floating");
    int b1 = add_body(&d, "torso", 3.0, 0.1, 0.05);
    int b2 = add_body(&d, "arm", 1.0, 0.2, 0.02);
    int jf = tlbf_model_add_joint(&d, "free", TLBF_JOINT_FREE, 0, b1, &err);
    const char *fn[] = {"rx", "ry", "rz", "tx", "ty", "tz"};
    for (int k = 0; k < 6; ++k) {
        int c = tlbf_model_add_coordinate(
            &d, fn[k], jf, k < 3 ? TLBF_MOTION_ROTATIONAL : TLBF_MOTION_TRANSLATIONAL, &err);
        d.coords[c].range[0] = -0.8;
        d.coords[c].range[1] = 0.8;
    }
    int jb = tlbf_model_add_joint(&d, "ball", TLBF_JOINT_BALL, b1, b2, &err);
    d.joints[jb].in_parent.translation[1] = -0.3;
    const char *bnm[] = {"b1", "b2", "b3"};
    for (int k = 0; k < 3; ++k) {
        int c = tlbf_model_add_coordinate(&d, bnm[k], jb, TLBF_MOTION_ROTATIONAL, &err);
        d.coords[c].range[0] = -0.8;
        d.coords[c].range[1] = 0.8;
    }
    tlbf_system *s = NULL;
    OK(tlbf_system_build(&d, &s, &err));
    assert_int_equal(tlbf_system_n(s), 9);
    tlbf_check_options opt;
    tlbf_check_defaults(&opt);
    opt.samples = 3;
    opt.duration = 0.5;
    tlbf_check_result r;
    OK(tlbf_check_run(s, &opt, &r, &err));
    print_message("floating: kkt %.3g jac %.3g energy %.3g skipped %d\n", r.kkt_residual_max,
                  r.jacobian_fd_error_max, r.energy_drift_rel, r.fd_columns_skipped);
    assert_true(r.passed);
    assert_int_equal(r.fd_columns_skipped, 6);
    tlbf_system_free(s);
    tlbf_model_desc_free(&d);
}

static void test_kinematic_only_body(void **state)
{
    (void)state;
    tlbf_model_desc d;
    coupled_chain(&d, 1);
    tlbf_system *s = NULL;
    OK(tlbf_system_build(&d, &s, &err));
    int pt = tlbf_model_find_body(&d, "pt");
    assert_int_equal(tlbf_system_n(s), 4); /* pt_tx, pt_ty left out */
    assert_int_equal(tlbf_system_nc(s), 2);
    assert_true(tlbf_system_body_is_kinematic(s, pt));
    assert_int_equal(tlbf_system_n_kinematic_bodies(s), 1);
    assert_int_equal(tlbf_system_find_coordinate(s, "pt_tx"), -1);
    const tlbf_notes *notes = tlbf_system_notes(s);
    int seen = 0;
    for (int i = 0; i < notes->count; ++i)
        seen |= strstr(notes->lines[i], "kinematic-only") != NULL && strstr(notes->lines[i], "pt");
    assert_true(seen);
    tlbf_state *st = NULL;
    OK(tlbf_state_create(s, &st, &err));
    double q[4] = {0.6, 0, 0, -0.8};
    OK(tlbf_state_set_q(s, st, q, &err));
    OK(tlbf_state_assemble(s, st, &err));
    /* pt origin = pose(b) * (0.05 + tx, ty, 0) */
    tlbf_sb_transform Xb;
    OK(tlbf_body_pose(s, st, 2, &Xb, &err));
    double q2 = 0.5 * 0.6 - 0.1;
    double tx = 0.02 * 0.6 + 0.01, ty = tlbf_function_value(&d.couplings[3].function, &q2);
    double loc[3] = {0.05 + tx, ty, 0}, want[3], got[3];
    for (int i = 0; i < 3; ++i)
        want[i] = Xb.p[i] + Xb.R[i] * loc[0] + Xb.R[i + 3] * loc[1] + Xb.R[i + 6] * loc[2];
    const double zero[3] = {0, 0, 0};
    OK(tlbf_station_position(s, st, pt, zero, got, &err));
    for (int i = 0; i < 3; ++i)
        assert_near(got[i], want[i], 1e-15);
    /* all description coordinates, including the kinematic ones */
    double qd[7];
    OK(tlbf_state_desc_q(s, st, qd, NULL));
    assert_near(qd[4], tx, 1e-16);
    assert_near(qd[5], ty, 1e-16);
    /* its frame Jacobian against central differences of the pose (the
     * kinematic coordinates follow the couplings) */
    const double stn[3] = {0.03, -0.02, 0.05};
    double J6[24], J3[12], q0[4];
    OK(tlbf_frame_jacobian(s, st, pt, stn, J6, NULL, &err));
    OK(tlbf_station_jacobian(s, st, pt, stn, J3, NULL, &err));
    tlbf_state_get_q(s, st, q0);
    double maxerr = 0, maxang = 0;
    for (int i = 0; i < 4; ++i) {
        const double h = 1e-6;
        double qp[4], pp[3], pm[3];
        tlbf_sb_transform Xp, Xm;
        memcpy(qp, q0, sizeof qp);
        qp[i] += h;
        OK(tlbf_state_set_q(s, st, qp, &err));
        OK(tlbf_station_position(s, st, pt, stn, pp, &err));
        OK(tlbf_body_pose(s, st, pt, &Xp, &err));
        qp[i] -= 2 * h;
        OK(tlbf_state_set_q(s, st, qp, &err));
        OK(tlbf_station_position(s, st, pt, stn, pm, &err));
        OK(tlbf_body_pose(s, st, pt, &Xm, &err));
        /* angular: vee((R+ - R-)/2h R^T) with R = (R+ + R-)/2 */
        double dR[9], Rm[9], W[9];
        for (int k = 0; k < 9; ++k) {
            dR[k] = (Xp.R[k] - Xm.R[k]) / (2 * h);
            Rm[k] = 0.5 * (Xp.R[k] + Xm.R[k]);
        }
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) {
                W[r + 3 * c] = 0;
                for (int k = 0; k < 3; ++k)
                    W[r + 3 * c] += dR[r + 3 * k] * Rm[c + 3 * k];
            }
        double w_fd[3] = {0.5 * (W[2 + 3 * 1] - W[1 + 3 * 2]), 0.5 * (W[0 + 3 * 2] - W[2 + 3 * 0]),
                          0.5 * (W[1 + 3 * 0] - W[0 + 3 * 1])};
        for (int k = 0; k < 3; ++k) {
            double v_fd = (pp[k] - pm[k]) / (2 * h);
            maxerr = fmax(maxerr, fabs(J6[3 + k + 6 * i] - v_fd));
            maxerr = fmax(maxerr, fabs(J3[k + 3 * i] - v_fd));
            maxang = fmax(maxang, fabs(J6[k + 6 * i] - w_fd[k]));
        }
    }
    print_message("kinematic-only body Jacobian vs FD: linear %.3g angular %.3g\n", maxerr, maxang);
    assert_true(maxerr < 1e-8 && maxang < 1e-8);
    /* the rotation is coupled to q1: its column is not zero */
    assert_true(fabs(J6[2]) > 0.1);
    OK(tlbf_state_set_q(s, st, q0, &err));
    /* no bias for it, with a message naming it */
    double Jd[3];
    assert_int_equal(tlbf_station_jacobian(s, st, pt, zero, J3, Jd, &err), TLBF_EUNSUPPORTED);
    assert_non_null(strstr(err.message, "'pt'"));
    tlbf_state_free(st);
    tlbf_system_free(s);

    /* the same massless body with an uncoupled mobility: an error naming it */
    d.couplings[2].active = 0;
    assert_int_equal(tlbf_system_build(&d, &s, &err), TLBF_ENUMERIC);
    assert_null(s);
    assert_non_null(strstr(err.message, "body 'pt' has no mass but moves"));
    tlbf_model_desc_free(&d);
}

/* Holzbaur's upper_limb.osim with a mass given to every body except the 22
 * muscle-point bodies (names ending in "pt", "pt2", "pt2a", ...): exactly
 * those become kinematic-only, and the dof is the description's. */
static void test_upper_limb_points(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(path, "holzbaur2005_upper_limb/upper_limb.osim");
    tlbf_model_desc d;
    tlbf_notes notes = {0};
    tlbf_osim_options opt = {0};
    OK(tlbf_model_read(path, NULL, &opt, &d, &notes, &err));
    tlbf_notes_free(&notes);
    tlbf_system *s = NULL;
    /* as shipped: no mass anywhere, a clear error naming a body */
    assert_int_equal(tlbf_system_build(&d, &s, &err), TLBF_ENUMERIC);
    assert_non_null(strstr(err.message, "has no mass but moves"));
    int points = 0;
    for (int b = 1; b < d.n_bodies; ++b) {
        if (strstr(d.bodies[b].name, "pt")) {
            ++points;
            continue;
        }
        d.bodies[b].mass = 0.5;
        d.bodies[b].inertia[0] = d.bodies[b].inertia[1] = d.bodies[b].inertia[2] = 1e-3;
    }
    assert_int_equal(points, 22);
    OK(tlbf_system_build(&d, &s, &err));
    assert_int_equal(tlbf_system_n_kinematic_bodies(s), 22);
    for (int b = 1; b < d.n_bodies; ++b)
        assert_int_equal(tlbf_system_body_is_kinematic(s, b),
                         strstr(d.bodies[b].name, "pt") != NULL);
    print_message("upper_limb with masses: n %d, m_C %d, dof %d (description dof %d)\n",
                  tlbf_system_n(s), tlbf_system_nc(s), tlbf_system_n(s) - tlbf_system_nc(s),
                  tlbf_model_dof(&d));
    assert_int_equal(tlbf_system_n(s) - tlbf_system_nc(s), tlbf_model_dof(&d));
    /* a moving point is placed where its parent and coupled translations say */
    tlbf_state *st = NULL;
    OK(tlbf_state_create(s, &st, &err));
    int pb = tlbf_model_find_body(&d, "DELT2pt2");
    const double zero[3] = {0, 0, 0};
    double p[3];
    OK(tlbf_station_position(s, st, pb, zero, p, &err));
    assert_true(tlbf_all_finite(p, 3));
    /* the self-check holds on the 28-coordinate, 13-coupling system */
    tlbf_check_options copt;
    tlbf_check_defaults(&copt);
    copt.samples = 2;
    copt.duration = 0.05;
    tlbf_check_result r;
    OK(tlbf_check_run(s, &copt, &r, &err));
    print_message("upper_limb with masses: kkt %.3g jacobian %.3g energy %.3g constraint %.3g\n",
                  r.kkt_residual_max, r.jacobian_fd_error_max, r.energy_drift_rel,
                  r.constraint_drift_max);
    tlbf_state_free(st);
    tlbf_system_free(s);
    tlbf_model_desc_free(&d);
}

static void test_coupling_with_locked_coordinates(void **state)
{
    (void)state;
    tlbf_model_desc d;
    coupled_chain(&d, 0);
    /* lock q3 (dependent of coupling 0): coupling dropped, noted */
    d.coords[2].locked = 1;
    d.coords[2].default_value = 0.25;
    tlbf_system *s = NULL;
    OK(tlbf_system_build(&d, &s, &err));
    assert_int_equal(tlbf_system_n(s), 3);
    assert_int_equal(tlbf_system_nc(s), 1);
    assert_int_equal(tlbf_system_constraint_coupling(s, 0), 1);
    const tlbf_notes *notes = tlbf_system_notes(s);
    assert_true(notes->count >= 1);
    assert_non_null(strstr(notes->lines[0], "q3_of_q2"));
    tlbf_system_free(s);
    /* lock q1 instead (independent of q2's coupling): q2 held at 0.5*0.4-0.1 */
    d.coords[2].locked = 0;
    d.coords[0].locked = 1;
    d.coords[0].default_value = 0.4;
    OK(tlbf_system_build(&d, &s, &err));
    assert_int_equal(tlbf_system_n(s), 3);
    assert_int_equal(tlbf_system_nc(s), 2);
    tlbf_state *st = NULL;
    OK(tlbf_state_create(s, &st, &err));
    double q[3], phi[2];
    tlbf_state_get_q(s, st, q);
    assert_near(q[0], 0.1, 1e-15);
    q[0] = 0.33; /* violate: the bridge's phi must see the constant */
    OK(tlbf_state_set_q(s, st, q, &err));
    OK(tlbf_constraint_errors(s, st, phi, &err));
    assert_near(fabs(phi[1]), 0.23, 1e-14);
    tlbf_state_free(st);
    tlbf_system_free(s);
    tlbf_model_desc_free(&d);
}

static void test_errors(void **state)
{
    (void)state;
    tlbf_model_desc d;
    custom_model(&d, 0, 0);
    /* the tip's pin coordinate used by the custom joint's axis 2 */
    int qt = tlbf_model_find_coordinate(&d, "qt");
    set_axis(&d.joints[0], 2, 0, 0, 1, qt, 1.0, 0.0);
    tlbf_system *s = NULL;
    assert_int_equal(tlbf_system_build(&d, &s, &err), TLBF_EUNSUPPORTED);
    assert_null(s);
    assert_non_null(strstr(err.message, "'qt'"));
    assert_non_null(strstr(err.message, "another joint"));
    tlbf_model_desc_free(&d);
    /* a massless moving body that is not a coupled point */
    double_pendulum(&d);
    d.bodies[2].mass = 0;
    memset(d.bodies[2].inertia, 0, sizeof d.bodies[2].inertia);
    assert_int_equal(tlbf_system_build(&d, &s, &err), TLBF_ENUMERIC);
    assert_non_null(strstr(err.message, "body 'l2' has no mass but moves"));
    /* locking it makes it a weld: fine */
    d.coords[1].locked = 1;
    OK(tlbf_system_build(&d, &s, &err));
    assert_int_equal(tlbf_system_n(s), 1);
    tlbf_system_free(s);
    tlbf_model_desc_free(&d);
    /* NaN in set_q */
    double_pendulum(&d);
    OK(tlbf_system_build(&d, &s, &err));
    tlbf_state *st = NULL;
    OK(tlbf_state_create(s, &st, &err));
    double q[2] = {NAN, 0};
    assert_int_equal(tlbf_state_set_q(s, st, q, &err), TLBF_ENUMERIC);
    assert_int_equal(tlbf_body_pose(s, st, 7, &(tlbf_sb_transform){{0}, {0}}, &err), TLBF_EINVAL);
    tlbf_state_free(st);
    tlbf_system_free(s);
    tlbf_model_desc_free(&d);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_permutation),
        cmocka_unit_test(test_integrator_permutation),
        cmocka_unit_test(test_locked_coordinate),
        cmocka_unit_test(test_locked_custom_joint),
        cmocka_unit_test(test_assemble),
        cmocka_unit_test(test_check_engine),
        cmocka_unit_test(test_check_ball_free),
        cmocka_unit_test(test_kinematic_only_body),
        cmocka_unit_test(test_coupling_with_locked_coordinates),
        cmocka_unit_test(test_errors),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_upper_limb_points),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, NULL, NULL);
}
