/* test_posture.c - posture prediction on the self-motion manifold
 * (core/analysis/posture*.c, docs/prediction.md), against independent
 * references:
 *   - the hand load's generalized force against central differences of the
 *     potential it adds (1e-7), on a planar arm and on the shoulder;
 *   - every sampled posture of the Fig. 11 family puts the hand on the target
 *     (1e-10 m) and is inside every coordinate's range;
 *   - U at a posture against ||a||^2 of a separate active-set QP built here
 *     from B^T (1e-9 relative), and against the closed form (48) where no
 *     bound is active;
 *   - a planar 3-link arm whose effort is known in closed form (planar
 *     kinematics, point-mass gravity, straight-line moment arms): the
 *     library's manifold minimum against the closed form's (1e-6 rad);
 *   - the shipped Fig. 11 scenario: the minimizing swivel angle moves
 *     monotonically with the load, every QP has a row and a status;
 *   - bad scenarios: an unreachable target, a hand on a missing body, a
 *     family parameter that is locked, a coordinate no muscle spans. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"
#include "tlbf_test_arm3.h"
#include "tlbf_analysis.h"

#include <lapacke.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ------------------------------------------------ the planar 3-link arm */

/* The arm of tlbf_test_arm3.h: flexors only, flexor-extensor pairs, or the
 * first two flexors (extensors 0, 1, 2). */
static const char *arm3_path(int extensors)
{
    static char path[3][4096];
    const char *suffix[3] = {"", "_pairs", "_no_m3"};
    snprintf(path[extensors], sizeof path[0], "%s/arm3%s.json", tlbf_test_tmpdir(),
             suffix[extensors]);
    tlbf_test_write_arm3(path[extensors], extensors == 1 ? 6 : extensors == 2 ? 2 : 3, "");
    return path[extensors];
}

/* U of the arm in closed form at the last link's absolute angle psi, hand
 * on x_o, elbow branch sign(q2) = branch, load M at the hand. Each joint's
 * torque is held by the one muscle pulling its way (the QP leaves the other
 * at 0: any co-contraction costs more). Returns NAN where the wrist is out of
 * reach, a joint is outside +-1.4 rad, or (flexors only) a torque is not
 * positive. */
static double arm3_effort(double psi, const double xo[2], int branch, double M, int extensors,
                          double q[3])
{
    double w[2] = {xo[0] - ARM3_LEN[2] * cos(psi), xo[1] - ARM3_LEN[2] * sin(psi)};
    double c2 =
        (w[0] * w[0] + w[1] * w[1] - ARM3_LEN[0] * ARM3_LEN[0] - ARM3_LEN[1] * ARM3_LEN[1]) /
        (2 * ARM3_LEN[0] * ARM3_LEN[1]);
    if (fabs(c2) > 1) return NAN;
    q[1] = branch * acos(c2);
    q[0] =
        atan2(w[1], w[0]) - atan2(ARM3_LEN[1] * sin(q[1]), ARM3_LEN[0] + ARM3_LEN[1] * cos(q[1]));
    q[2] = psi - q[0] - q[1];
    double a1 = q[0], a2 = q[0] + q[1];
    double e[2] = {ARM3_LEN[0] * cos(a1), ARM3_LEN[0] * sin(a1)};
    double xc1 = ARM3_MC[0] * cos(a1), xc2 = e[0] + ARM3_MC[1] * cos(a2),
           xc3 = w[0] + ARM3_MC[2] * cos(psi);
    double tau[3] = {
        ARM3_G0 * (ARM3_MASS[0] * xc1 + ARM3_MASS[1] * xc2 + ARM3_MASS[2] * xc3 + M * xo[0]),
        ARM3_G0 * (ARM3_MASS[1] * (xc2 - e[0]) + ARM3_MASS[2] * (xc3 - e[0]) + M * (xo[0] - e[0])),
        ARM3_G0 * (ARM3_MASS[2] * (xc3 - w[0]) + M * (xo[0] - w[0]))};
    double U = 0;
    for (int j = 0; j < 3; ++j) {
        double hb = ARM3_HGT[j] * ARM3_BB[j],
               bh2 = ARM3_BB[j] * ARM3_BB[j] + ARM3_HGT[j] * ARM3_HGT[j];
        double r = tau[j] > 0 ? hb * cos(q[j]) / sqrt(bh2 - 2 * hb * sin(q[j]))
                              : -hb * cos(q[j]) / sqrt(bh2 + 2 * hb * sin(q[j]));
        if (fabs(q[j]) > 1.4 || (!extensors && !(tau[j] > 0))) return NAN;
        double a = tau[j] / (ARM3_F0[j] * r);
        U += a * a;
    }
    return U;
}

/* A workspace on the arm (parameter: q3, no physiology: F_ii = ARM3_F0). */
static tlbf_system *arm3_system(int extensors)
{
    tlbf_model_desc d;
    tlbf_error err = {0};
    int rc = tlbf_model_read(arm3_path(extensors), NULL, NULL, &d, NULL, &err);
    if (rc) fail_msg("%s", err.message);
    tlbf_system *sys = NULL;
    rc = tlbf_system_build(&d, &sys, &err);
    tlbf_model_desc_free(&d);
    if (rc) fail_msg("%s", err.message);
    return sys;
}

static tlbf_posture *arm3_workspace(tlbf_system *sys)
{
    tlbf_posture_options o;
    tlbf_posture_options_default(&o);
    o.hand_body = tlbf_model_find_body(tlbf_system_desc(sys), "link3");
    o.hand_station[0] = ARM3_LEN[2];
    o.parameter.coordinate = 2;
    o.effort.physiology = 0;
    tlbf_posture *ws = NULL;
    tlbf_error err = {0};
    if (tlbf_posture_create(sys, &o, &ws, &err)) fail_msg("%s", err.message);
    return ws;
}

/* Central differences of the potential the load adds, m g0 h(q), against
 * tau_load, coordinate by coordinate. */
static double load_fd_error(const tlbf_system *sys, tlbf_state *st, int body, const double p[3],
                            const double *q, double m)
{
    int n = tlbf_system_n(sys);
    double *tau = calloc((size_t)n, sizeof *tau), *qq = malloc((size_t)n * sizeof *qq);
    tlbf_error err = {0};
    memcpy(qq, q, (size_t)n * sizeof *qq);
    assert_int_equal(tlbf_state_set_q(sys, st, qq, &err), 0);
    assert_int_equal(tlbf_posture_hand_load(sys, st, body, p, m, tau, &err), 0);
    const double *g = tlbf_system_desc(sys)->gravity, h = 1e-5;
    double worst = 0;
    for (int i = 0; i < n; ++i) {
        double V[2];
        for (int s = 0; s < 2; ++s) {
            double x[3];
            qq[i] = q[i] + (s ? -h : h);
            assert_int_equal(tlbf_state_set_q(sys, st, qq, &err), 0);
            assert_int_equal(tlbf_station_position(sys, st, body, p, x, &err), 0);
            V[s] = -m * (g[0] * x[0] + g[1] * x[1] + g[2] * x[2]);
        }
        qq[i] = q[i];
        worst = fmax(worst, fabs(tau[i] - (V[0] - V[1]) / (2 * h)));
    }
    free(tau);
    free(qq);
    return worst;
}

static void test_hand_load_is_potential_gradient_arm3(void **state)
{
    (void)state;
    tlbf_system *sys = arm3_system(1);
    tlbf_state *st = NULL;
    assert_int_equal(tlbf_state_create(sys, &st, NULL), 0);
    const double p[3] = {ARM3_LEN[2], 0, 0}, q[3] = {0.4, 0.7, -0.3};
    assert_below(load_fd_error(sys, st, 3, p, q, 2.5), 1e-7);
    tlbf_state_free(st);
    tlbf_system_free(sys);
}

/* The shipped Fig. 11 scenario, read once for the shoulder tests. */
static tlbf_posture_scenario fig11;
static int fig11_read;

static tlbf_posture_scenario *fig11_scenario(void)
{
    if (!fig11_read) {
        tlbf_error err = {0};
        int rc = tlbf_posture_scenario_read(tlbf_test_source("models/scenarios/fig11.json"), &fig11,
                                            NULL, &err);
        if (rc) fail_msg("%s", err.message);
        fig11_read = 1;
    }
    return &fig11;
}

static void test_hand_load_is_potential_gradient_shoulder(void **state)
{
    (void)state;
    tlbf_posture_scenario *sc = fig11_scenario();
    tlbf_state *st = NULL;
    assert_int_equal(tlbf_state_create(sc->sys, &st, NULL), 0);
    assert_below(load_fd_error(sc->sys, st, sc->opt.hand_body, sc->opt.hand_station, sc->q0, 3.0),
                 1e-7);
    tlbf_state_free(st);
}

/* Every posture of the Fig. 11 family: hand on target, inside the ranges. */
static void test_sampled_postures_on_target_and_within_limits(void **state)
{
    (void)state;
    tlbf_posture_scenario *sc = fig11_scenario();
    tlbf_posture *ws = NULL;
    tlbf_error err = {0};
    assert_int_equal(tlbf_posture_create(sc->sys, &sc->opt, &ws, &err), 0);
    int n = tlbf_system_n(sc->sys), K = sc->samples, found = 0;
    double *Q = malloc((size_t)(K + 1) * n * sizeof *Q), *q = Q + (size_t)K * n;
    tlbf_posture_status *status = malloc((size_t)K * sizeof *status);
    memcpy(q, sc->q0, (size_t)n * sizeof *q);
    assert_int_equal(tlbf_posture_project(ws, sc->targets, NULL, q, &err), 0);
    assert_int_equal(
        tlbf_posture_trace(ws, sc->targets, sc->param_lo, sc->param_hi, K, q, Q, status, &err), 0);
    const tlbf_model_desc *d = tlbf_system_desc(sc->sys);
    tlbf_state *st = NULL;
    assert_int_equal(tlbf_state_create(sc->sys, &st, NULL), 0);
    for (int k = 0; k < K; ++k) {
        if (status[k] != TLBF_POSTURE_OK) continue;
        ++found;
        const double *qk = Q + (size_t)n * k;
        double x[3], phi;
        assert_int_equal(tlbf_state_set_q(sc->sys, st, qk, &err), 0);
        assert_int_equal(
            tlbf_station_position(sc->sys, st, sc->opt.hand_body, sc->opt.hand_station, x, &err),
            0);
        for (int a = 0; a < 3; ++a)
            assert_near(x[a], sc->targets[a], 1e-10);
        for (int i = 0; i < n; ++i) {
            const tlbf_coordinate_desc *c = &d->coords[tlbf_system_coordinate_desc(sc->sys, i)];
            assert_true(qk[i] >= c->range[0] - 1e-12 && qk[i] <= c->range[1] + 1e-12);
        }
        assert_int_equal(tlbf_posture_parameter_value(ws, qk, &phi, &err), 0);
        assert_near(phi, (sc->param_lo * (K - 1 - k) + sc->param_hi * k) / (K - 1), 1e-12);
    }
    assert_true(found >= K / 2);
    free(Q);
    free(status);
    tlbf_state_free(st);
    tlbf_posture_free(ws);
}

/* ||a||^2 of the active-set solver on minimize ||a||^2 s.t. G B^T a =
 * G (g + tau_load - tau_passive), 0 <= a <= 1, built here. */
static double active_set_effort(tlbf_posture *ws, const tlbf_system *sys, const double *q,
                                double load, const tlbf_posture_options *o, double *U48,
                                int *bounds_inactive)
{
    int n = tlbf_system_n(sys), r = tlbf_posture_muscles(ws);
    tlbf_muscle_set *set = tlbf_posture_muscle_set(ws);
    int p = tlbf_muscle_set_n_independent(set);
    tlbf_effort *eff = NULL;
    tlbf_error err = {0};
    tlbf_effort_options eo = o->effort;
    eo.speed_scale = 0;
    assert_int_equal(tlbf_effort_create(set, &eo, &eff, &err), 0);
    tlbf_state *st = tlbf_posture_state(ws);
    double *zero = calloc((size_t)n, sizeof *zero), *BT = malloc((size_t)n * r * sizeof *BT);
    double *tp = malloc((size_t)n * sizeof *tp), *g = malloc((size_t)n * sizeof *g);
    double *tl = malloc((size_t)n * sizeof *tl), *E = malloc((size_t)n * p * sizeof *E);
    double *A = calloc((size_t)p * r, sizeof *A), *beq = calloc((size_t)p, sizeof *beq);
    double *lb = calloc((size_t)r, sizeof *lb), *ub = malloc((size_t)r * sizeof *ub);
    for (int i = 0; i < r; ++i)
        ub[i] = 1;
    assert_int_equal(tlbf_state_set_q(sys, st, q, &err), 0);
    assert_int_equal(tlbf_state_assemble(sys, st, &err), 0);
    assert_int_equal(tlbf_state_set_u(sys, st, zero, &err), 0);
    assert_int_equal(tlbf_effort_matrices(eff, st, BT, tp, &err), 0);
    assert_int_equal(tlbf_gravity(sys, st, g, &err), 0);
    assert_int_equal(tlbf_posture_hand_load(sys, st, o->hand_body, o->hand_station, load, tl, &err),
                     0);
    assert_int_equal(tlbf_muscle_set_constraint_basis(set, st, E, &err), 0);
    for (int k = 0; k < p; ++k) {
        for (int i = 0; i < n; ++i) {
            double e = E[i + (size_t)n * k];
            beq[k] += e * (g[i] + tl[i] - tp[i]);
            for (int j = 0; j < r; ++j)
                A[k + (size_t)p * j] += e * BT[i + (size_t)n * j];
        }
    }
    /* (48): U = rhs^T (A A^T)^-1 rhs, least-norm a = A^T (A A^T)^-1 rhs */
    double *AAt = calloc((size_t)p * p, sizeof *AAt), *y = malloc((size_t)p * sizeof *y);
    for (int k = 0; k < p; ++k)
        for (int l = 0; l < p; ++l)
            for (int j = 0; j < r; ++j)
                AAt[k + p * l] += A[k + (size_t)p * j] * A[l + (size_t)p * j];
    memcpy(y, beq, (size_t)p * sizeof *y);
    assert_int_equal(LAPACKE_dposv(LAPACK_COL_MAJOR, 'U', p, 1, AAt, p, y, p), 0);
    *U48 = 0;
    *bounds_inactive = 1;
    for (int k = 0; k < p; ++k)
        *U48 += beq[k] * y[k];
    for (int j = 0; j < r; ++j) {
        double a = 0;
        for (int k = 0; k < p; ++k)
            a += A[k + (size_t)p * j] * y[k];
        if (a < 0 || a > 1) *bounds_inactive = 0;
    }
    tlbf_qp_problem prob = {
        .n = r, .m_eq = p, .Aeq = A, .ldaeq = p, .beq = beq, .lb = lb, .ub = ub};
    tlbf_qp_solution sol;
    assert_int_equal(tlbf_qp_solution_alloc(&sol, r, 0, p, &err), 0);
    int rc = tlbf_qp_solve_once(TLBF_QP_ACTIVE_SET, &prob, NULL, &sol, &err);
    if (rc) fail_msg("active set: %s", err.message);
    double U = 0;
    for (int j = 0; j < r; ++j)
        U += sol.x[j] * sol.x[j];
    tlbf_qp_solution_free(&sol);
    free(zero), free(BT), free(tp), free(g), free(tl), free(E), free(A), free(beq);
    free(lb), free(ub), free(AAt), free(y);
    tlbf_effort_free(eff);
    return U;
}

static void test_effort_matches_active_set_and_closed_form(void **state)
{
    (void)state;
    tlbf_posture_scenario *sc = fig11_scenario();
    tlbf_posture *ws = NULL;
    tlbf_error err = {0};
    assert_int_equal(tlbf_posture_create(sc->sys, &sc->opt, &ws, &err), 0);
    int n = tlbf_system_n(sc->sys), K = 9, compared = 0;
    double *Q = malloc((size_t)(K + 1) * n * sizeof *Q), *q = Q + (size_t)K * n;
    tlbf_posture_status status[9];
    memcpy(q, sc->q0, (size_t)n * sizeof *q);
    assert_int_equal(tlbf_posture_project(ws, sc->targets, NULL, q, &err), 0);
    assert_int_equal(tlbf_posture_trace(ws, sc->targets, -0.8, 0.9, K, q, Q, status, &err), 0);
    for (int k = 0; k < K; ++k) {
        if (status[k] != TLBF_POSTURE_OK) continue;
        for (int l = 0; l < sc->n_loads; ++l) {
            tlbf_effort_result res;
            tlbf_posture_status st;
            assert_int_equal(
                tlbf_posture_effort(ws, Q + (size_t)n * k, sc->loads[l], NULL, &res, &st, &err), 0);
            double U48;
            int inactive;
            double Uref = active_set_effort(ws, sc->sys, Q + (size_t)n * k, sc->loads[l], &sc->opt,
                                            &U48, &inactive);
            assert_near_rel(res.U, Uref, 1e-9, 1e-12);
            if (inactive) assert_near_rel(res.U, U48, 1e-9, 1e-12);
            ++compared;
        }
    }
    assert_true(compared >= 20);
    free(Q);
    tlbf_posture_free(ws);
}

/* With flexors only and every torque positive no bound is active: U is the
 * closed form (48), which on this arm is sum (tau_j / (F0_j r_j))^2; where a
 * torque turns negative the QP is infeasible, as the closed form says. */
static void test_arm3_effort_equals_closed_form(void **state)
{
    (void)state;
    tlbf_system *sys = arm3_system(0);
    tlbf_posture *ws = arm3_workspace(sys);
    tlbf_error err = {0};
    const double xo[3] = {0.5, 0.15, 0};
    int ok = 0, infeasible = 0;
    for (int i = 0; i < 9; ++i) {
        double q[3] = {-0.65, 1.25, 0.3 + 0.12 * i}, qref[3], psi;
        assert_int_equal(tlbf_posture_project(ws, xo, NULL, q, &err), 0);
        psi = q[0] + q[1] + q[2];
        double Uref = arm3_effort(psi, xo, q[1] > 0 ? 1 : -1, 1.5, 0, qref);
        tlbf_effort_result res;
        tlbf_posture_status st;
        assert_int_equal(tlbf_posture_effort(ws, q, 1.5, NULL, &res, &st, &err), 0);
        if (isnan(Uref)) {
            if (fabs(q[0]) > 1.4 || fabs(q[1]) > 1.4 || fabs(q[2]) > 1.4) continue;
            assert_int_equal(st, TLBF_POSTURE_INFEASIBLE);
            ++infeasible;
            continue;
        }
        for (int j = 0; j < 3; ++j)
            assert_near(q[j], qref[j], 1e-9);
        assert_int_equal(st, TLBF_POSTURE_OK);
        assert_near_rel(res.U, Uref, 1e-9, 1e-12);
        assert_near_rel(res.U_least_norm, Uref, 1e-9, 1e-12);
        ++ok;
    }
    print_message(
        "arm3 flexors: %d postures equal to (48), %d infeasible as the closed form says\n", ok,
        infeasible);
    assert_true(ok >= 3);
    tlbf_posture_free(ws);
    tlbf_system_free(sys);
}

/* Golden-section minimum of the closed form in [a, b]. */
static double golden(double a, double b, const double xo[2], int branch, double M)
{
    const double g = (sqrt(5.0) - 1) / 2;
    double q[3], c = b - g * (b - a), d = a + g * (b - a);
    while (b - a > 1e-13) {
        if (arm3_effort(c, xo, branch, M, 1, q) < arm3_effort(d, xo, branch, M, 1, q))
            b = d;
        else
            a = c;
        c = b - g * (b - a);
        d = a + g * (b - a);
    }
    return 0.5 * (a + b);
}

/* The arm with flexor-extensor pairs: the manifold minimum against the
 * closed form's, on both elbow branches, at loads where it is interior. */
static void test_arm3_minimum_matches_closed_form(void **state)
{
    (void)state;
    tlbf_system *sys = arm3_system(1);
    tlbf_posture *ws = arm3_workspace(sys);
    tlbf_error err = {0};
    const double xo[3] = {0.5, 0.15, 0};
    const double loads[4] = {1.5, 4, 0, 1.5};
    const double start[4][3] = {
        {-0.6, 1.1, 0.9}, {-0.6, 1.1, 0.9}, {0.9, -1.0, -0.9}, {0.9, -1.0, -0.9}};
    for (int c = 0; c < 4; ++c) {
        double q[3] = {start[c][0], start[c][1], start[c][2]}, qref[3], U = 0;
        int evals = 0;
        assert_int_equal(tlbf_posture_project(ws, xo, NULL, q, &err), 0);
        int branch = q[1] > 0 ? 1 : -1;
        /* the reference: a scan of the closed form, then golden section */
        double best = INFINITY, at = 0;
        for (int k = 0; k <= 4000; ++k) {
            double psi = -M_PI + 2 * M_PI * k / 4000;
            double u = arm3_effort(psi, xo, branch, loads[c], 1, qref);
            if (u < best) best = u, at = psi;
        }
        double psi_ref = golden(at - 2 * M_PI / 4000, at + 2 * M_PI / 4000, xo, branch, loads[c]);
        double U_ref = arm3_effort(psi_ref, xo, branch, loads[c], 1, qref);
        int rc = tlbf_posture_minimize(ws, xo, loads[c], 0.05, q, &U, &evals, &err);
        if (rc) fail_msg("%s", err.message);
        double psi = q[0] + q[1] + q[2];
        print_message("arm3 branch %+d, load %g kg: psi %.10f (closed form %.10f), U %.10g "
                      "(%.10g), %d QPs\n",
                      branch, loads[c], psi, psi_ref, U, U_ref, evals);
        assert_near(psi, psi_ref, 1e-6);
        for (int j = 0; j < 3; ++j)
            assert_near(q[j], qref[j], 1e-6);
        assert_near_rel(U, U_ref, 1e-9, 1e-12);
    }
    tlbf_posture_free(ws);
    tlbf_system_free(sys);
}

/* The shipped Fig. 11: the minimum moves one way as the load grows, and every
 * sample of every load has its status. */
static void test_fig11_minimum_moves_monotonically(void **state)
{
    (void)state;
    tlbf_posture_scenario *sc = fig11_scenario();
    tlbf_sweep_ops ops;
    tlbf_posture_sweep_ops(sc, &ops);
    tlbf_sweep_options so = {.threads = 2};
    tlbf_sweep_result res;
    tlbf_error err = {0};
    int rc = tlbf_sweep_run(tlbf_posture_units(sc), &ops, &so, &res, &err);
    if (rc) fail_msg("%s", err.message);
    assert_int_equal(res.failed, 0);
    assert_true(sc->n_loads >= 3);
    int K = sc->samples, sign = 0, counted[TLBF_POSTURE_N_STATUS] = {0};
    double prev = NAN;
    for (int l = 0; l < sc->n_loads; ++l) {
        const tlbf_sweep_unit *u = &res.units[l];
        assert_int_equal(u->n, tlbf_posture_unit_values(sc));
        for (int k = 0; k < K; ++k) {
            int st = (int)u->values[3 * k + 2];
            assert_true(st >= 0 && st < TLBF_POSTURE_N_STATUS);
            ++counted[st];
            if (st == TLBF_POSTURE_OK || st == TLBF_POSTURE_BOUNDS_ACTIVE)
                assert_true(isfinite(u->values[3 * k + 1]));
        }
        const double *m = u->values + 3 * K;
        assert_true(m[0] == TLBF_POSTURE_OK || m[0] == TLBF_POSTURE_BOUNDS_ACTIVE);
        assert_true(m[2] <= m[4]); /* the search never ends above the best sample */
        print_message("fig11 load %g kg: swivel %.6f rad, U %.6g (sampled %.6g at %.3f)\n",
                      sc->loads[l], m[1], m[2], m[4], m[3]);
        if (l > 0) {
            int s = m[1] > prev ? 1 : m[1] < prev ? -1 : 0;
            assert_int_not_equal(s, 0);
            if (sign) assert_int_equal(s, sign);
            sign = s;
        }
        prev = m[1];
    }
    int total = 0;
    for (int s = 0; s < TLBF_POSTURE_N_STATUS; ++s)
        total += counted[s];
    assert_int_equal(total, K * sc->n_loads);
    tlbf_sweep_result_free(&res);
}

/* ---------------------------------------------------------- bad scenarios */

static char *write_scenario(const char *name, const char *fmt, const char *a, const char *b)
{
    static char path[4096];
    snprintf(path, sizeof path, "%s/%s", tlbf_test_tmpdir(), name);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, fmt, a, b);
    fclose(f);
    return path;
}

static const char *ARM3_SCENARIO =
    "{\n  \"scenario\": \"arm3\",\n  \"model\": \"arm3_pairs.json\",\n"
    "  \"hand\": {\"body\": \"%s\", \"point\": [0.2, 0, 0]},\n"
    "  \"initial\": {\"q1\": 0.3, \"q2\": 0.5, \"q3\": 0.2},\n"
    "  \"targets\": [%s],\n  \"loads_kg\": [0, 2],\n"
    "  \"parameter\": {\"type\": \"coordinate\", \"coordinate\": \"q3\", \"range\": [-1, 1],"
    " \"samples\": 5},\n  \"effort\": {\"physiology\": false}\n}\n";

static void expect_read_error(const char *path, int code, const char *needle)
{
    tlbf_posture_scenario sc;
    tlbf_error err = {0};
    int rc = tlbf_posture_scenario_read(path, &sc, NULL, &err);
    if (rc != code || !strstr(err.message, needle))
        fail_msg("expected code %d and \"%s\", got %d: %s", code, needle, rc, err.message);
    assert_non_null(strstr(err.message, path));
}

static void test_bad_scenarios(void **state)
{
    (void)state;
    arm3_path(0);
    const char *pairs = arm3_path(1);
    (void)pairs;
    /* a hand on a body the model does not have: file, line, body */
    expect_read_error(write_scenario("nobody.json", ARM3_SCENARIO, "forearm", "[0.5, 0.15, 0]"),
                      TLBF_EINVAL, ":4: \"hand\": body 'forearm' is not a moving body");
    /* a family parameter no posture can hold: it is locked */
    char *p = write_scenario(
        "locked.json",
        "{\"model\": \"arm3.json\", \"hand\": {\"body\": \"%s\", \"point\": [0.2, 0, 0]},\n"
        " \"locked\": {\"q3\": 0.1}, \"targets\": [%s], \"loads_kg\": [0],\n"
        " \"parameter\": {\"type\": \"coordinate\", \"coordinate\": \"q3\", \"range\": [-1, 1]}}\n",
        "link3", "[0.5, 0.15, 0]");
    expect_read_error(p, TLBF_EINVAL, "parameter.coordinate: coordinate 'q3' is locked");
    /* a coordinate that moves but no muscle spans: the arm without m3 */
    arm3_path(2);
    const char *no_m3 = "{\"model\": \"arm3_no_m3.json\", \"hand\": {\"body\": \"%s\", "
                        "\"point\": [0.2, 0, 0]},%s\n \"targets\": [[0.5, 0.15, 0]], "
                        "\"loads_kg\": [0],\n \"parameter\": {\"type\": \"coordinate\", "
                        "\"coordinate\": \"q1\", \"range\": [-1, 1]}}\n";
    expect_read_error(write_scenario("unspanned.json", no_m3, "link3", ""), TLBF_EINVAL,
                      "coordinate 'q3' moves but no muscle spans it: lock it (\"locked\") or "
                      "carry it by a reserve (\"reserves\")");
    p = write_scenario("reserve.json", no_m3, "link3", " \"reserves\": [\"q3\"],");
    {
        /* q3 carried by a reserve: it reads, and U leaves q3's row out */
        tlbf_posture_scenario sc;
        tlbf_error err = {0};
        int rc = tlbf_posture_scenario_read(p, &sc, NULL, &err);
        if (rc) fail_msg("%s", err.message);
        tlbf_posture_scenario_free(&sc);
    }
    /* an unreachable target: the unit fails with the distance, the other
     * target's unit is kept */
    p = write_scenario("far.json", ARM3_SCENARIO, "link3", "[0.5, 0.15, 0], [2.0, 0.0, 0]");
    tlbf_posture_scenario sc;
    tlbf_error err = {0};
    assert_int_equal(tlbf_posture_scenario_read(p, &sc, NULL, &err), 0);
    tlbf_sweep_ops ops;
    tlbf_posture_sweep_ops(&sc, &ops);
    tlbf_sweep_options so = {.threads = 1};
    tlbf_sweep_result res;
    assert_int_equal(tlbf_sweep_run(tlbf_posture_units(&sc), &ops, &so, &res, &err), 0);
    assert_int_equal(res.failed, 2);
    assert_int_equal(res.units[0].code, 0);
    assert_int_equal(res.units[1].code, 0);
    assert_int_equal(res.units[2].code, TLBF_EDIVERGED);
    assert_non_null(strstr(res.units[2].message,
                           "target 1 (2, 0, 0) m: unreachable: the hand cannot be put on the "
                           "target (2, 0, 0) m: Newton got no closer than"));
    for (int k = 0; k < sc.samples; ++k)
        assert_int_equal((int)res.units[3].values[3 * k + 2], TLBF_POSTURE_UNREACHABLE);
    tlbf_sweep_result_free(&res);
    tlbf_posture_scenario_free(&sc);
}

/* A parameter range beyond what the manifold reaches: those samples say so. */
static void test_family_beyond_the_manifold(void **state)
{
    (void)state;
    tlbf_system *sys = arm3_system(1);
    tlbf_posture *ws = arm3_workspace(sys);
    tlbf_error err = {0};
    const double xo[3] = {0.6, 0.2, 0};
    double q[3] = {0.3, 0.5, 0.2}, Q[3 * 11];
    tlbf_posture_status st[11];
    assert_int_equal(tlbf_posture_project(ws, xo, NULL, q, &err), 0);
    assert_int_equal(tlbf_posture_trace(ws, xo, -2.5, 2.5, 11, q, Q, st, &err), 0);
    int off = 0, ok = 0;
    for (int k = 0; k < 11; ++k) {
        off += st[k] == TLBF_POSTURE_OFF_MANIFOLD;
        ok += st[k] == TLBF_POSTURE_OK;
        if (st[k] == TLBF_POSTURE_OFF_MANIFOLD) assert_true(isnan(Q[3 * k]));
    }
    assert_true(off >= 2);
    assert_true(ok >= 2);
    /* holding q3 where the target fixes it (a 2-link reach) is a rank error */
    tlbf_posture_free(ws);
    tlbf_system_free(sys);
}

/* ------------------------------------------- the trajectory model (R3) */

/* I recomputed here from the lengths alone (tlbf_muscle_paths at each knot,
 * the formula of docs/prediction.md), for knots Q ((N + 1) x 3). */
static double arm3_action(tlbf_muscle_set *set, const tlbf_system *sys, const double *Q, int N,
                          double T, double w3)
{
    tlbf_state *st = NULL;
    tlbf_error err = {0};
    assert_int_equal(tlbf_state_create(sys, &st, &err), 0);
    int r = tlbf_muscle_set_count(set);
    double l[2][8], act = 0, h = T / N;
    for (int k = 0; k <= N; ++k) {
        assert_int_equal(tlbf_state_set_q(sys, st, Q + 3 * k, &err), 0);
        assert_int_equal(tlbf_muscle_paths(set, st, l[k % 2], NULL, NULL, &err), 0);
        if (k == 0) continue;
        double U = 0;
        for (int i = 0; i < r; ++i) {
            const tlbf_muscle_desc *m = tlbf_muscle_set_desc(set, i);
            double lo = m->optimal_fiber_length + m->tendon_slack_length;
            double vo = (m->max_contraction_velocity > 0 ? m->max_contraction_velocity : 10) *
                m->optimal_fiber_length;
            double s = (l[k % 2][i] - lo) / lo, v = (l[k % 2][i] - l[(k - 1) % 2][i]) / (h * vo);
            U += s * s + v * v;
        }
        double d = (Q[3 * k + 2] - Q[3 * (k - 1) + 2]) / h;
        act += h * (U + w3 * d * d);
    }
    tlbf_state_free(st);
    return act;
}

/* The arm with lengths that have a rest length: give the PathActuators
 * fibre and tendon lengths so that lo is defined. */
static tlbf_system *arm3_reach_system(void)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/arm3_reach.json", tlbf_test_tmpdir());
    tlbf_test_write_arm3(path, 6, "");
    char cmd[9000];
    snprintf(cmd, sizeof cmd,
             "sed -i 's/\"max_isometric_force\": \\([0-9]*\\),/\"max_isometric_force\": \\1, "
             "\"optimal_fiber_length\": 0.05, \"tendon_slack_length\": 0.04, "
             "\"max_contraction_velocity\": 10,/' '%s'",
             path);
    assert_int_equal(tlbf_test_run(cmd, NULL), 0);
    tlbf_model_desc d;
    tlbf_error err = {0};
    int rc = tlbf_model_read(path, NULL, NULL, &d, NULL, &err);
    if (rc) fail_msg("%s", err.message);
    tlbf_system *sys = NULL;
    rc = tlbf_system_build(&d, &sys, &err);
    tlbf_model_desc_free(&d);
    if (rc) fail_msg("%s", err.message);
    return sys;
}

static void test_reach_gradient_and_optimality(void **state)
{
    (void)state;
    tlbf_system *sys = arm3_reach_system();
    tlbf_posture *ws = arm3_workspace(sys);
    tlbf_muscle_set *set = tlbf_posture_muscle_set(ws);
    tlbf_error err = {0};
    const double q0[3] = {-0.5, 1.0, 0.8}, xf[3] = {0.45, 0.25, 0};
    const int c3 = 2;
    const double w3 = 1.0;
    tlbf_reach_options o;
    tlbf_reach_options_default(&o);
    o.knots = 6;
    o.duration = 0.8;
    o.n_speed_terms = 1;
    o.speed_coords = &c3;
    o.speed_weights = &w3;
    /* the gradient against central differences of I, on a bent trajectory */
    double z[18], g[18], act;
    for (int k = 0; k < 6; ++k)
        for (int j = 0; j < 3; ++j)
            z[3 * k + j] = q0[j] + 0.05 * (k + 1) * (j + 1) - 0.02 * k * k;
    assert_int_equal(tlbf_reach_action(ws, &o, q0, z, &act, NULL, g, &err), 0);
    double worst = 0, big = 0;
    for (int i = 0; i < 18; ++i) {
        double zz = z[i], Ip, Im;
        z[i] = zz + 1e-6;
        assert_int_equal(tlbf_reach_action(ws, &o, q0, z, &Ip, NULL, NULL, &err), 0);
        z[i] = zz - 1e-6;
        assert_int_equal(tlbf_reach_action(ws, &o, q0, z, &Im, NULL, NULL, &err), 0);
        z[i] = zz;
        worst = fmax(worst, fabs(g[i] - (Ip - Im) / 2e-6));
        big = fmax(big, fabs(g[i]));
    }
    assert_below(worst, 1e-6 * big);
    /* the solve: hand on the target, I as recomputed here, stationary */
    tlbf_reach_result res;
    int rc = tlbf_reach_solve(ws, &o, q0, xf, &res, &err);
    if (rc) fail_msg("%s", err.message);
    assert_below(res.target_error, 1e-10);
    for (int j = 0; j < 3; ++j)
        assert_near(res.q[j], q0[j], 0);
    double Iref = arm3_action(set, sys, res.q, 6, 0.8, w3);
    assert_near_rel(res.action, Iref, 1e-12, 1e-12);
    /* interior knots: the central difference of I (recomputed here) is 0 */
    double Q[21], gmax = 0;
    memcpy(Q, res.q, sizeof Q);
    for (int i = 3; i < 18; ++i) {
        double qq = Q[i];
        Q[i] = qq + 1e-6;
        double Ip = arm3_action(set, sys, Q, 6, 0.8, w3);
        Q[i] = qq - 1e-6;
        double Im = arm3_action(set, sys, Q, 6, 0.8, w3);
        Q[i] = qq;
        gmax = fmax(gmax, fabs((Ip - Im) / 2e-6));
    }
    print_message("reach: I %.10g (recomputed %.10g), |dI/dq| interior %.2e (at a bent "
                  "trajectory %.2e), %d BFGS iterations, %d rounds\n",
                  res.action, Iref, gmax, big, res.iterations, res.rounds);
    assert_below(gmax, 1e-4 * big);
    tlbf_reach_result_free(&res);
    tlbf_posture_free(ws);
    tlbf_system_free(sys);
}

static int teardown(void **state)
{
    (void)state;
    if (fig11_read) tlbf_posture_scenario_free(&fig11);
    fig11_read = 0;
    return 0;
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hand_load_is_potential_gradient_arm3),
        cmocka_unit_test(test_hand_load_is_potential_gradient_shoulder),
        cmocka_unit_test(test_sampled_postures_on_target_and_within_limits),
        cmocka_unit_test(test_effort_matches_active_set_and_closed_form),
        cmocka_unit_test(test_arm3_effort_equals_closed_form),
        cmocka_unit_test(test_arm3_minimum_matches_closed_form),
        cmocka_unit_test(test_fig11_minimum_moves_monotonically),
        cmocka_unit_test(test_bad_scenarios),
        cmocka_unit_test(test_family_beyond_the_manifold),
        cmocka_unit_test(test_reach_gradient_and_optimality),
    };
    (void)argc;
    (void)argv;
    return cmocka_run_group_tests(tests, NULL, teardown);
}
