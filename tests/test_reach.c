/* test_reach.c - reconstruction R1 of the trajectory model (task-level
 * control of the hand with null-space descent of a static effort;
 * core/control/reach_r1.c, docs/prediction.md "R1"), against independent
 * references, on a planar 3-link arm with flexor-extensor pairs whose
 * lengths are known in closed form, and on the shipped constrained shoulder:
 *   - the closed loop is decoupled: at sampled states the hand acceleration
 *     of the bridge's forward dynamics under the law's torque equals f*
 *     (1e-9), and the null-space term moves the hand by nothing
 *     (J M^-1 N^T tau0 = 0 through forward dynamics, 1e-10);
 *   - the hand converges to x_f (1e-6 m), the null-space projection of the
 *     central-difference gradient of U_s vanishes at the end, U_s ends below
 *     the k_U = 0 run's and at the least-U_s posture of the self-motion
 *     manifold: for U_s = the first sum of (91), a golden-section search
 *     over the closed-form manifold here; for U_s = U(q) of (52), the
 *     existing posture search tlbf_posture_minimize (1e-6 rad);
 *   - on the shoulder (fig13.json as shipped, 0.6 s), the posture ends at a
 *     minimum of U_s along the 1-D manifold, by central differences of
 *     postures re-projected at fixed elv_angle (within 5e-3 rad);
 *   - R1's action on R3's knots is at least R3's (R3 minimizes it);
 *   - bad scenarios: gains that are not positive, an unknown method, an
 *     unreachable target, a hand on a missing body, a run stopped by its
 *     step bound (its samples so far are written). */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"
#include "tlbf_test_arm3.h"
#include "tlbf_analysis.h"
#include "tlbf_control.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ------------------------------------------------ the planar 3-link arm */

/* The arm of tlbf_test_arm3.h with flexor-extensor pairs whose rest length
 * l_o = optimal fibre + tendon slack = LO. */
static const double LO = 0.09;

static const char *arm_path(void)
{
    static char path[4096];
    snprintf(path, sizeof path, "%s/arm3_r1.json", tlbf_test_tmpdir());
    tlbf_test_write_arm3(path, 6,
                         ", \"optimal_fiber_length\": 0.05, \"tendon_slack_length\": 0.04, "
                         "\"max_contraction_velocity\": 10");
    return path;
}

static tlbf_system *arm_system(void)
{
    tlbf_model_desc d;
    tlbf_error err = {0};
    int rc = tlbf_model_read(arm_path(), NULL, NULL, &d, NULL, &err);
    if (rc) fail_msg("%s", err.message);
    tlbf_system *sys = NULL;
    rc = tlbf_system_build(&d, &sys, &err);
    tlbf_model_desc_free(&d);
    if (rc) fail_msg("%s", err.message);
    return sys;
}

static const double HAND[3] = {0.2, 0, 0};

static tlbf_posture *arm_workspace(tlbf_system *sys)
{
    tlbf_posture_options o;
    tlbf_posture_options_default(&o);
    o.hand_body = tlbf_model_find_body(tlbf_system_desc(sys), "link3");
    memcpy(o.hand_station, HAND, sizeof HAND);
    o.parameter.coordinate = 2;
    o.effort.physiology = 0;
    tlbf_posture *ws = NULL;
    tlbf_error err = {0};
    if (tlbf_posture_create(sys, &o, &ws, &err)) fail_msg("%s", err.message);
    return ws;
}

static tlbf_reach_r1 *arm_law(tlbf_system *sys, tlbf_posture *ws, const tlbf_reach_r1_options *o,
                              const double xf[3])
{
    tlbf_reach_r1 *law = NULL;
    tlbf_error err = {0};
    int hand = tlbf_model_find_body(tlbf_system_desc(sys), "link3");
    if (tlbf_reach_r1_create(ws, hand, HAND, o, xf, &law, &err)) fail_msg("%s", err.message);
    return law;
}

/* U_s in closed form: sum over the six muscles of ((l - LO) / LO)^2. */
static double lengths_Us(const double q[3])
{
    double U = 0;
    for (int j = 0; j < 3; ++j)
        for (int sgn = -1; sgn <= 1; sgn += 2) {
            double hb = ARM3_HGT[j] * ARM3_BB[j];
            double l = sqrt(ARM3_BB[j] * ARM3_BB[j] + ARM3_HGT[j] * ARM3_HGT[j] +
                            sgn * 2 * hb * sin(q[j]));
            U += (l - LO) / LO * ((l - LO) / LO);
        }
    return U;
}

/* The posture with the last link at absolute angle psi and the hand on xo
 * (closed-form inverse kinematics on the elbow branch sign(q2) = branch). */
static int arm_ik(double psi, const double xo[2], int branch, double q[3])
{
    double w[2] = {xo[0] - ARM3_LEN[2] * cos(psi), xo[1] - ARM3_LEN[2] * sin(psi)};
    double c2 =
        (w[0] * w[0] + w[1] * w[1] - ARM3_LEN[0] * ARM3_LEN[0] - ARM3_LEN[1] * ARM3_LEN[1]) /
        (2 * ARM3_LEN[0] * ARM3_LEN[1]);
    if (fabs(c2) > 1) return 0;
    q[1] = branch * acos(c2);
    q[0] =
        atan2(w[1], w[0]) - atan2(ARM3_LEN[1] * sin(q[1]), ARM3_LEN[0] + ARM3_LEN[1] * cos(q[1]));
    q[2] = psi - q[0] - q[1];
    return 1;
}

static double Us_at_psi(double psi, const double xo[2], int branch)
{
    double q[3];
    return arm_ik(psi, xo, branch, q) ? lengths_Us(q) : INFINITY;
}

/* The least-U_s posture on the manifold: a scan of psi, then golden section. */
static double least_Us_psi(const double xo[2], int branch)
{
    double best = INFINITY, at = 0;
    for (int k = 0; k <= 4000; ++k) {
        double psi = -M_PI + 2 * M_PI * k / 4000, u = Us_at_psi(psi, xo, branch);
        if (u < best) best = u, at = psi;
    }
    const double g = (sqrt(5.0) - 1) / 2;
    double a = at - 2 * M_PI / 4000, b = at + 2 * M_PI / 4000;
    double c = b - g * (b - a), d = a + g * (b - a);
    while (b - a > 1e-13) {
        if (Us_at_psi(c, xo, branch) < Us_at_psi(d, xo, branch))
            b = d;
        else
            a = c;
        c = b - g * (b - a);
        d = a + g * (b - a);
    }
    return 0.5 * (a + b);
}

/* The tangent of the manifold at q: the null vector of the planar hand
 * Jacobian (closed form), and the central-difference gradient of U_s along it. */
static double tangent_gradient(const double q[3])
{
    double a[3] = {q[0], q[0] + q[1], q[0] + q[1] + q[2]}, J[2][3];
    for (int j = 0; j < 3; ++j) {
        J[0][j] = J[1][j] = 0;
        for (int i = j; i < 3; ++i) {
            J[0][j] -= ARM3_LEN[i] * sin(a[i]);
            J[1][j] += ARM3_LEN[i] * cos(a[i]);
        }
    }
    double t[3] = {J[0][1] * J[1][2] - J[0][2] * J[1][1], J[0][2] * J[1][0] - J[0][0] * J[1][2],
                   J[0][0] * J[1][1] - J[0][1] * J[1][0]};
    double nt = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]), d = 0;
    for (int j = 0; j < 3; ++j) {
        double qp[3] = {q[0], q[1], q[2]}, qm[3] = {q[0], q[1], q[2]};
        qp[j] += 1e-6;
        qm[j] -= 1e-6;
        d += t[j] / nt * (lengths_Us(qp) - lengths_Us(qm)) / 2e-6;
    }
    return d;
}

static void options(tlbf_reach_r1_options *o, double duration, double k_U)
{
    tlbf_reach_r1_options_default(o);
    o->kp = 400;
    o->kv = 40;
    o->k_U = k_U;
    o->kv_posture = 8;
    o->duration = duration;
    o->output_interval = 0.05;
    o->axes = 3; /* x, y: the arm moves in its plane */
}

static const double Q0[3] = {-0.5, 1.0, 0.8}, XF[3] = {0.45, 0.25, 0};

/* ------------------------------------------------------------ the tests */

/* Hand acceleration = f* and J M^-1 N^T tau0 = 0, through the bridge's
 * forward dynamics, at states with speeds, on sys (task rows `axes`). */
static void check_decoupling(tlbf_system *sys, tlbf_reach_r1 *law, int hand, const double st3[3],
                             const double *q, const double *u, int axes, double *worst_acc,
                             double *worst_null)
{
    int n = tlbf_system_n(sys), nc = tlbf_system_nc(sys);
    tlbf_error err = {0};
    tlbf_state *st = NULL;
    assert_int_equal(tlbf_state_create(sys, &st, &err), 0);
    assert_int_equal(tlbf_state_set_q(sys, st, q, &err), 0);
    assert_int_equal(tlbf_state_assemble(sys, st, &err), 0);
    assert_int_equal(tlbf_state_set_u(sys, st, u, &err), 0);
    if (nc > 0) { /* speeds on the constraint manifold: project u by Theta */
        double *uq = calloc((size_t)n, sizeof *uq), *tau = calloc((size_t)n, sizeof *tau);
        assert_int_equal(tlbf_reach_r1_law(law, st, tau, NULL, NULL, &err), 0);
        const tlbf_control *c = tlbf_reach_r1_control(law);
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j)
                uq[i] += c->Theta[i + (size_t)n * j] * u[j];
        assert_int_equal(tlbf_state_set_u(sys, st, uq, &err), 0);
        free(uq);
        free(tau);
    }
    double *tau = calloc((size_t)n, sizeof *tau), *tn = calloc((size_t)n, sizeof *tn);
    double *udot = calloc((size_t)n, sizeof *udot), *u0 = calloc((size_t)n, sizeof *u0);
    double *zero = calloc((size_t)n, sizeof *zero), *J = calloc(3 * (size_t)n, sizeof *J);
    double *lam = calloc((size_t)nc + 1, sizeof *lam), *uu = calloc((size_t)n, sizeof *uu);
    double fstar[3], jb[3];
    assert_int_equal(tlbf_reach_r1_law(law, st, tau, fstar, tn, &err), 0);
    tlbf_state_get_u(sys, st, uu);
    assert_int_equal(tlbf_forward_dynamics(sys, st, tau, udot, lam, &err), 0);
    assert_int_equal(tlbf_station_jacobian(sys, st, hand, st3, J, jb, &err), 0);
    int row = 0;
    for (int a = 0; a < 3; ++a) {
        if (!(axes & (1 << a))) continue;
        double acc = jb[a];
        for (int j = 0; j < n; ++j)
            acc += J[a + 3 * (size_t)j] * udot[j];
        *worst_acc = fmax(*worst_acc, fabs(acc - fstar[row]) / fmax(1.0, fabs(fstar[row])));
        ++row;
    }
    /* forward dynamics is affine in tau: J (qdd(tau_null) - qdd(0)) = J M^-1 Theta^T N^T tau0 */
    assert_int_equal(tlbf_forward_dynamics(sys, st, tn, udot, lam, &err), 0);
    assert_int_equal(tlbf_forward_dynamics(sys, st, zero, u0, lam, &err), 0);
    double big = 0;
    for (int j = 0; j < n; ++j)
        big = fmax(big, fabs(udot[j] - u0[j]));
    for (int a = 0; a < 3; ++a) {
        if (!(axes & (1 << a))) continue;
        double d = 0;
        for (int j = 0; j < n; ++j)
            d += J[a + 3 * (size_t)j] * (udot[j] - u0[j]);
        *worst_null = fmax(*worst_null, fabs(d));
    }
    assert_true(big > 1e-3); /* the null-space term does move the posture */
    free(tau);
    free(tn);
    free(udot);
    free(u0);
    free(zero);
    free(J);
    free(lam);
    free(uu);
    tlbf_state_free(st);
}

static void test_law_is_decoupled_arm(void **state)
{
    (void)state;
    tlbf_system *sys = arm_system();
    tlbf_posture *ws = arm_workspace(sys);
    tlbf_reach_r1_options o;
    options(&o, 1, 20);
    tlbf_reach_r1 *law = arm_law(sys, ws, &o, XF);
    int hand = tlbf_model_find_body(tlbf_system_desc(sys), "link3");
    double acc = 0, null = 0;
    for (int s = 0; s < 8; ++s) {
        double q[3] = {Q0[0] + 0.1 * s, Q0[1] - 0.07 * s, Q0[2] + 0.05 * (s % 3)};
        double u[3] = {0.3 * sin(s), -0.5 * cos(1.3 * s), 0.8 * sin(0.7 * s + 1)};
        check_decoupling(sys, law, hand, HAND, q, u, o.axes, &acc, &null);
    }
    print_message("arm: |hand acceleration - f*| %.2e (relative), |J M^-1 N^T tau0| %.2e m/s^2\n",
                  acc, null);
    assert_below(acc, 1e-9);
    assert_below(null, 1e-10);
    tlbf_reach_r1_free(law);
    tlbf_posture_free(ws);
    tlbf_system_free(sys);
}

/* The same identities on the shipped constrained shoulder (fig13.json):
 * Lambda_c, Theta and N_c^T of docs/math.md sec. 4, the girdle passive. */
/* The shipped fig13.json, its posture workspace (with `parameter`, when not
 * NULL, the family coordinate) and its R1 law. */
static void open_fig13(tlbf_posture_scenario *sc, const char *parameter, tlbf_posture **ws,
                       tlbf_reach_r1 **law)
{
    tlbf_error err = {0};
    if (tlbf_posture_scenario_read(tlbf_test_source("models/scenarios/fig13.json"), sc, NULL, &err))
        fail_msg("%s", err.message);
    assert_int_equal(sc->reach_method, TLBF_REACH_METHOD_BOTH);
    if (parameter) {
        sc->opt.parameter.type = TLBF_POSTURE_PARAM_COORDINATE;
        sc->opt.parameter.coordinate =
            tlbf_model_find_coordinate(tlbf_system_desc(sc->sys), parameter);
        assert_true(sc->opt.parameter.coordinate >= 0);
    }
    assert_int_equal(tlbf_posture_create(sc->sys, &sc->opt, ws, &err), 0);
    if (tlbf_reach_r1_create(*ws, sc->opt.hand_body, sc->opt.hand_station, &sc->reach_r1,
                             sc->targets, law, &err))
        fail_msg("%s", err.message);
}

static void test_law_is_decoupled_shoulder(void **state)
{
    (void)state;
    tlbf_posture_scenario sc;
    tlbf_posture *ws = NULL;
    tlbf_reach_r1 *law = NULL;
    open_fig13(&sc, NULL, &ws, &law);
    int n = tlbf_system_n(sc.sys);
    assert_true(tlbf_system_nc(sc.sys) > 0);
    double *q = calloc((size_t)n, sizeof *q), *u = calloc((size_t)n, sizeof *u), acc = 0, null = 0;
    for (int s = 0; s < 3; ++s) {
        for (int i = 0; i < n; ++i) {
            q[i] = sc.q0[i] + 0.1 * s * sin(i + 1.0);
            u[i] = 0.4 * cos(1.7 * i + s);
        }
        check_decoupling(sc.sys, law, sc.opt.hand_body, sc.opt.hand_station, q, u, 7, &acc, &null);
    }
    print_message("shoulder: |hand acceleration - f*| %.2e (relative), |J M^-1 N_c^T tau0| "
                  "%.2e m/s^2\n",
                  acc, null);
    assert_below(acc, 1e-9);
    assert_below(null, 1e-10);
    free(q);
    free(u);
    tlbf_reach_r1_free(law);
    tlbf_posture_free(ws);
    tlbf_posture_scenario_free(&sc);
}

static void run(tlbf_reach_r1 *law, tlbf_reach_r1_result *res)
{
    tlbf_error err = {0};
    if (tlbf_reach_r1_run(law, Q0, res, &err)) fail_msg("%s", err.message);
}

/* U_s = the first sum of (91): the hand on x_f, the posture at the least
 * U_s of the manifold (closed form + golden section), below the k_U = 0 run. */
static void test_converges_to_least_lengths_effort(void **state)
{
    (void)state;
    tlbf_system *sys = arm_system();
    tlbf_posture *ws = arm_workspace(sys);
    tlbf_reach_r1_options o;
    options(&o, 6, 20);
    tlbf_reach_r1 *law = arm_law(sys, ws, &o, XF);
    tlbf_reach_r1_result res, res0;
    run(law, &res);
    tlbf_reach_r1_free(law);
    o.k_U = 0;
    law = arm_law(sys, ws, &o, XF);
    run(law, &res0);
    tlbf_reach_r1_free(law);
    const double *qf = res.q + 3 * (size_t)(res.samples - 1);
    const double *qf0 = res0.q + 3 * (size_t)(res0.samples - 1);
    double psi = least_Us_psi(XF, qf[1] > 0 ? 1 : -1), qref[3];
    assert_true(arm_ik(psi, XF, qf[1] > 0 ? 1 : -1, qref));
    double Us = lengths_Us(qf), Us0 = lengths_Us(qf0), Uref = lengths_Us(qref);
    double tg = tangent_gradient(qf);
    print_message("R1 lengths: hand %.2e m from x_f, |u| %.2e, tangent dU_s %.2e (library %.2e); "
                  "U_s %.10f (k_U = 0: %.10f; least on the manifold %.10f); q - q_ref = (%.1e, "
                  "%.1e, %.1e); %ld steps, %.2f s CPU\n",
                  res.target_error, res.final_speed, tg, res.null_gradient, Us, Us0, Uref,
                  qf[0] - qref[0], qf[1] - qref[1], qf[2] - qref[2], res.steps, res.cpu_seconds);
    assert_below(res.target_error, 1e-6);
    assert_int_equal(res.first_out_of_range, -1);    /* inside the arm's ranges throughout */
    assert_near(res.Us[res.samples - 1], Us, 1e-12); /* the library's U_s is (91)'s first sum */
    assert_below(fabs(tg), 1e-6);
    assert_below(res.null_gradient, 1e-6);
    assert_below(Us, Us0 - 1e-3);
    for (int j = 0; j < 3; ++j)
        assert_near(qf[j], qref[j], 1e-6);
    assert_near(Us, Uref, 1e-9);
    tlbf_reach_r1_result_free(&res);
    tlbf_reach_r1_result_free(&res0);
    tlbf_posture_free(ws);
    tlbf_system_free(sys);
}

/* U_s = U(q) of (52): the final posture is the existing posture search's. */
static void test_converges_to_posture_search_minimum(void **state)
{
    (void)state;
    tlbf_system *sys = arm_system();
    tlbf_posture *ws = arm_workspace(sys);
    tlbf_reach_r1_options o;
    options(&o, 6, 20);
    o.effort = TLBF_REACH_EFFORT_ACTIVATION;
    o.load_kg = 1.5;
    tlbf_reach_r1 *law = arm_law(sys, ws, &o, XF);
    tlbf_reach_r1_result res;
    run(law, &res);
    tlbf_reach_r1_free(law);
    const double *qf = res.q + 3 * (size_t)(res.samples - 1);
    double q[3] = {Q0[0], Q0[1], Q0[2]}, U = 0;
    int evals = 0;
    tlbf_error err = {0};
    assert_int_equal(tlbf_posture_project(ws, XF, NULL, q, &err), 0);
    if (tlbf_posture_minimize(ws, XF, o.load_kg, 0.05, q, &U, &evals, &err))
        fail_msg("%s", err.message);
    print_message("R1 activation: hand %.2e m, U_s %.10g (posture search %.10g, %d QPs), q - q_ref "
                  "= (%.1e, %.1e, %.1e), null-space gradient %.2e; %ld steps, %.2f s CPU\n",
                  res.target_error, res.Us[res.samples - 1], U, evals, qf[0] - q[0], qf[1] - q[1],
                  qf[2] - q[2], res.null_gradient, res.steps, res.cpu_seconds);
    assert_below(res.target_error, 1e-6);
    for (int j = 0; j < 3; ++j)
        assert_near(qf[j], q[j], 1e-6);
    assert_near_rel(res.Us[res.samples - 1], U, 1e-9, 1e-12);
    assert_below(res.Us[res.samples - 1], res.Us[0]);
    tlbf_reach_r1_result_free(&res);
    tlbf_posture_free(ws);
    tlbf_system_free(sys);
}

/* U_s at the manifold point whose elv_angle is `elv` (Newton from q, in/out). */
static double shoulder_Us_at(tlbf_posture *ws, tlbf_reach_r1 *law, const tlbf_system *sys,
                             const double *x_f, double elv, double *q)
{
    tlbf_error err = {0};
    if (tlbf_posture_project(ws, x_f, &elv, q, &err)) fail_msg("%s", err.message);
    tlbf_state *st = NULL;
    assert_int_equal(tlbf_state_create(sys, &st, &err), 0);
    assert_int_equal(tlbf_state_set_q(sys, st, q, &err), 0);
    assert_int_equal(tlbf_state_assemble(sys, st, &err), 0);
    double Us = 0;
    if (tlbf_reach_r1_static_effort(law, st, &Us, NULL, &err)) fail_msg("%s", err.message);
    tlbf_state_free(st);
    return Us;
}

/* The shipped fig13.json's R1 run on the constrained shoulder (4 moving
 * coordinates, 3-D hand: a 1-D self-motion manifold, parameterized here by
 * elv_angle through Newton re-projection, an independent route to U_s along
 * it): within the scenario's 0.6 s the hand is on the target and the
 * posture is at a minimum of U_s along the manifold, by central differences
 * of the re-projected postures (not the library's gradient), with the
 * library's |Z^T grad U_s| agreeing. */
static void test_converges_on_shoulder(void **state)
{
    (void)state;
    tlbf_posture_scenario sc;
    tlbf_posture *ws = NULL;
    tlbf_reach_r1 *law = NULL;
    open_fig13(&sc, "elv_angle", &ws, &law);
    const int elv = sc.opt.parameter.coordinate;
    tlbf_error err = {0};
    tlbf_reach_r1_result res;
    if (tlbf_reach_r1_run(law, sc.q0, &res, &err)) fail_msg("%s", err.message);
    const int n = tlbf_system_n(sc.sys);
    const double *qf = res.q + (size_t)n * (size_t)(res.samples - 1);
    double *q = malloc((size_t)n * sizeof *q);
    assert_non_null(q);
    const double h = 1e-3, e0 = qf[elv], Uf = res.Us[res.samples - 1];
    const double offsets[5] = {-0.1, -h, 0, h, 0.1};
    double U[5];
    for (int k = 0; k < 5; ++k) {
        memcpy(q, qf, (size_t)n * sizeof *q);
        U[k] = shoulder_Us_at(ws, law, sc.sys, sc.targets, e0 + offsets[k], q);
    }
    const double slope = (U[3] - U[1]) / (2 * h), curv = (U[3] - 2 * U[2] + U[1]) / (h * h);
    print_message(
        "R1 shoulder (fig13.json, %.2g s): hand %.2e m from x_f, U_s %.6f -> %.10f; "
        "along the manifold dU_s/d elv_angle %.2e (curvature %.3g), library |Z^T grad "
        "U_s| %.2e; U_s at elv_angle -+0.1 rad: %.6f %.6f (re-projected: %+.1e); %ld steps, "
        "%.2f s CPU\n",
        sc.reach_r1.duration, res.target_error, res.Us[0], Uf, slope, curv, res.null_gradient, U[0],
        U[4], U[2] - Uf, res.steps, res.cpu_seconds);
    assert_below(res.target_error, 1e-6);
    assert_int_equal(res.first_out_of_range, -1);
    /* re-projecting the final posture (1.8e-7 m off x_f at the run's
     * accuracy) moves it by that much only */
    assert_near(U[2], Uf, 1e-6);
    assert_true(curv > 0);
    /* within 5e-3 rad (elv_angle) of the minimum along the manifold, within
     * 1e-5 of its U_s (the quadratic's), and below both far sides */
    assert_below(fabs(slope / curv), 5e-3);
    assert_below(slope * slope / (2 * curv), 1e-5);
    assert_true(U[0] > Uf && U[4] > Uf);
    assert_below(res.null_gradient, 2e-3);
    assert_below(Uf, res.Us[0] - 0.2);
    free(q);
    tlbf_reach_r1_result_free(&res);
    tlbf_reach_r1_free(law);
    tlbf_posture_free(ws);
    tlbf_posture_scenario_free(&sc);
}

/* R3 minimizes the discretized action: R1's movement on R3's knots cannot
 * do better (a consistency check of both). */
static void test_r1_action_at_least_r3(void **state)
{
    (void)state;
    tlbf_system *sys = arm_system();
    tlbf_posture *ws = arm_workspace(sys);
    const int c3 = 2;
    const double w3 = 1.0;
    tlbf_reach_options r3o;
    tlbf_reach_options_default(&r3o);
    r3o.knots = 6;
    r3o.duration = 0.8;
    r3o.n_speed_terms = 1;
    r3o.speed_coords = &c3;
    r3o.speed_weights = &w3;
    tlbf_reach_r1_options o;
    options(&o, 0.8, 20);
    o.kp = 900;
    o.kv = 60;
    o.knots = 6;
    o.n_speed_terms = 1;
    o.speed_coords = &c3;
    o.speed_weights = &w3;
    tlbf_reach_r1 *law = arm_law(sys, ws, &o, XF);
    tlbf_reach_r1_result r1;
    run(law, &r1);
    tlbf_reach_r1_free(law);
    tlbf_reach_result r3;
    tlbf_error err = {0};
    if (tlbf_reach_solve(ws, &r3o, Q0, XF, &r3, &err)) fail_msg("%s", err.message);
    double on_knots = 0, moved = 0;
    if (tlbf_reach_r1_action_on_knots(ws, &r3o, &r1, XF, &on_knots, &moved, &err))
        fail_msg("%s", err.message);
    print_message("R1 on R3's knots: I = %.10g (last knot moved %.1e rad onto x_f), R3: I = "
                  "%.10g; R1's own integral %.10g\n",
                  on_knots, moved, r3.action, r1.action);
    assert_below(moved, 1e-4);
    assert_true(on_knots >= r3.action);
    /* a different duration is not the same problem */
    r3o.duration = 0.7;
    assert_int_equal(tlbf_reach_r1_action_on_knots(ws, &r3o, &r1, XF, &on_knots, NULL, &err),
                     TLBF_EINVAL);
    assert_non_null(strstr(err.message, "R1 ran 0.8 s and R3's 6 knots span 0.7 s"));
    tlbf_reach_result_free(&r3);
    tlbf_reach_r1_result_free(&r1);
    tlbf_posture_free(ws);
    tlbf_system_free(sys);
}

/* ------------------------------------------------------- bad scenarios */

static const char *scenario(const char *name, const char *hand, const char *target, const char *r1)
{
    static char path[4096];
    char model[4096];
    snprintf(model, sizeof model, "%s", arm_path());
    snprintf(path, sizeof path, "%s/%s", tlbf_test_tmpdir(), name);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(
        f,
        "{\n  \"scenario\": \"arm3_r1\",\n  \"model\": \"%s\",\n"
        "  \"hand\": {\"body\": \"%s\", \"point\": [0.2, 0, 0]},\n"
        "  \"initial\": {\"q1\": -0.5, \"q2\": 1.0, \"q3\": 0.8},\n"
        "  \"targets\": [%s],\n  \"effort\": {\"physiology\": false},\n"
        "  \"figure\": {\"plane\": \"xy\", \"points\": [{\"body\": \"link1\", \"point\": [0, 0, "
        "0]}, "
        "{\"body\": \"link2\", \"point\": [0, 0, 0]}, {\"body\": \"link3\", \"point\": [0, 0, 0]}, "
        "{\"body\": \"link3\", \"point\": [0.2, 0, 0]}]},\n"
        "  \"reach\": {\"method\": \"R1\", \"duration\": 0.5,\n"
        "    \"R1\": {%s}}\n}\n",
        model, hand, target, r1);
    fclose(f);
    return path;
}

static void expect_cli_error(const char *path, const char *needle)
{
    char args[9000], *out = NULL, *errout = NULL;
    snprintf(args, sizeof args, "reach '%s' --out '%s/bad_out' --no-plot", path,
             tlbf_test_tmpdir());
    int code = tlbf_test_run_tlbf(args, &out, &errout);
    if (code != 1 || !errout || !strstr(errout, needle) || !strstr(errout, path) ||
        !strstr(errout, "tlbf: error:"))
        fail_msg("expected exit 1 with \"%s\" and the file, got %d: %s", needle, code,
                 errout ? errout : "");
    free(out);
    free(errout);
}

static void test_bad_scenarios(void **state)
{
    (void)state;
    const char *ok = "\"kp\": 400, \"kv\": 40, \"axes\": \"xy\"";
    expect_cli_error(scenario("kp0.json", "link3", "[0.45, 0.25, 0]", "\"kp\": 0, \"kv\": 40"),
                     ":10: reach.R1.kp = 0: must be > 0 (1/s^2)");
    expect_cli_error(scenario("kvneg.json", "link3", "[0.45, 0.25, 0]", "\"kv\": -2"),
                     ":10: reach.R1.kv = -2: must be > 0 (1/s)");
    expect_cli_error(scenario("kU.json", "link3", "[0.45, 0.25, 0]", "\"k_U\": -1"),
                     ":10: reach.R1.k_U = -1: must be >= 0");
    expect_cli_error(scenario("axes.json", "link3", "[0.45, 0.25, 0]", "\"axes\": \"xx\""),
                     ":10: reach.R1.axes: ground axes of the hand task");
    expect_cli_error(scenario("effort.json", "link3", "[0.45, 0.25, 0]", "\"effort\": \"fat\""),
                     ":10: reach.R1.effort: \"lengths\"");
    expect_cli_error(scenario("key.json", "link3", "[0.45, 0.25, 0]", "\"kq\": 1"),
                     ":10: reach.R1: unknown key \"kq\"");
    /* a hand (where the load of the activation effort acts) on a body the model lacks */
    expect_cli_error(scenario("nobody.json", "forearm", "[0.45, 0.25, 0]", ok),
                     ":4: \"hand\": body 'forearm' is not a moving body");
    /* a target out of reach: said before the run, with the target */
    expect_cli_error(scenario("far.json", "link3", "[2, 0, 0]", ok),
                     "reach R1: \"targets\"[0]: the hand cannot be put on the target (2, 0, 0) m");
    /* an unknown method */
    char *p = (char *)scenario("method.json", "link3", "[0.45, 0.25, 0]", ok);
    char cmd[9000];
    snprintf(cmd, sizeof cmd, "sed -i 's/\"method\": \"R1\"/\"method\": \"R2\"/' '%s'", p);
    assert_int_equal(tlbf_test_run(cmd, NULL), 0);
    expect_cli_error(p, ":9: reach.method: \"R1\", \"R3\" or \"both\"");
    /* a run stopped by its step bound: the message names it, the samples so far are kept */
    expect_cli_error(scenario("steps.json", "link3", "[0.45, 0.25, 0]",
                              "\"kp\": 400, \"kv\": 40, \"axes\": \"xy\", \"max_steps\": 40"),
                     "reach R1 (reach.R1.max_steps): the step limit of 40 integrator steps was "
                     "reached");
    char csv[4200];
    snprintf(csv, sizeof csv, "%s/bad_out/reach_r1.csv", tlbf_test_tmpdir());
    FILE *f = fopen(csv, "r");
    assert_non_null(f);
    int rows = 0;
    for (int c; (c = fgetc(f)) != EOF;)
        rows += c == '\n';
    fclose(f);
    print_message("a run stopped at 40 steps kept %d rows of reach_r1.csv\n", rows - 1);
    assert_true(rows - 1 >= 2 && rows - 1 < 51);
}

/* The CLI on a good R1 scenario: the files, and the summary's numbers. */
static void test_cli_files(void **state)
{
    (void)state;
    const char *p = scenario("good.json", "link3", "[0.45, 0.25, 0]",
                             "\"kp\": 400, \"kv\": 40, \"axes\": \"xy\", \"k_U\": 20, "
                             "\"kv_posture\": 8, \"duration\": 1.5, \"output_interval\": 0.05");
    char args[9000], *out = NULL;
    snprintf(args, sizeof args, "reach '%s' --out '%s/good_out'", p, tlbf_test_tmpdir());
    int code = tlbf_test_run_tlbf(args, &out, NULL);
    if (code != 0) fail_msg("exit %d: %s", code, out ? out : "");
    assert_non_null(strstr(out, "reach R1: 1.5 s"));
    const char *files[] = {"reach_r1.sto", "reach_r1.csv", "reach_r1_summary.json", "arm3_r1.svg",
                           "arm3_r1.png"};
    for (int i = 0; i < 5; ++i) {
        char path[4200];
        struct stat sb;
        snprintf(path, sizeof path, "%s/good_out/%s", tlbf_test_tmpdir(), files[i]);
        if (stat(path, &sb) != 0 || sb.st_size == 0) fail_msg("%s missing or empty", path);
    }
    free(out);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_law_is_decoupled_arm),
        cmocka_unit_test(test_law_is_decoupled_shoulder),
        cmocka_unit_test(test_converges_to_least_lengths_effort),
        cmocka_unit_test(test_converges_to_posture_search_minimum),
        cmocka_unit_test(test_converges_on_shoulder),
        cmocka_unit_test(test_r1_action_at_least_r3),
        cmocka_unit_test(test_bad_scenarios),
        cmocka_unit_test(test_cli_files),
    };
    (void)argc;
    (void)argv;
    return cmocka_run_group_tests(tests, NULL, NULL);
}
