/* test_bridge_sim.c - integration through the bridge (Simbody's
 * Runge-Kutta-Merson with constraint projection) against closed forms and
 * invariants:
 *   - simple pendulum: small-angle period vs 2 pi sqrt(l/g) (zero crossings
 *     located by cubic Hermite interpolation of q with qdot = u);
 *   - conservative 5-link chain: energy drift over 1 s at accuracy 1e-8;
 *   - coupled 13-coordinate chain under a force callback: couplings kept;
 *   - a gravity-compensating callback (tau = g, queried on the callback's
 *     state view) holds the chain still;
 *   - a callback error stops integration with its code; NaN forces too;
 *   - two integrators on two threads give bit-identical results to serial.
 * Uses only the C API. */
#include "test_bridge_models.h"
#include "tlbf_test_util.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>

#define NMAX 13
#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ----------------------------------------------------------- pendulum */

static tlbf_sb_model *pendulum(double l, double g0, tlbf_error *err)
{
    const double grav[3] = {0, -g0, 0};
    tlbf_sb_builder *b = NULL;
    if (tlbf_sb_builder_create(grav, &b, err)) return NULL;
    const double com[3] = {0, -l, 0}, I0[6] = {0, 0, 0, 0, 0, 0};
    tlbf_sb_joint j = bm_joint(TLBF_SB_PIN, bm_identity(), bm_identity());
    int body, q0;
    if (tlbf_sb_add_body(b, "bob", 1.0, com, I0, 0, &j, &body, &q0, err)) {
        tlbf_sb_builder_free(b);
        return NULL;
    }
    tlbf_sb_model *m = NULL;
    if (tlbf_sb_build(b, &m, err)) return NULL;
    return m;
}

/* Root in [0, h] of the cubic Hermite interpolant of (q0, v0) -> (q1, v1). */
static double hermite_root(double q0, double v0, double q1, double v1, double h)
{
    double s = q0 / (q0 - q1); /* linear guess in [0, 1] */
    for (int it = 0; it < 50; ++it) {
        const double s2 = s * s, s3 = s2 * s;
        const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s;
        const double h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
        const double f = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1;
        const double d = (6 * s2 - 6 * s) * q0 + (3 * s2 - 4 * s + 1) * h * v0 +
            (-6 * s2 + 6 * s) * q1 + (3 * s2 - 2 * s) * h * v1;
        const double ds = f / d;
        s -= ds;
        if (fabs(ds) < 1e-16) break;
    }
    return s * h;
}

static void test_pendulum_period(void **state)
{
    (void)state;
    tlbf_error err = {0};
    const double l = 0.75, g0 = 9.80665, theta0 = 1e-3;
    tlbf_sb_model *m = pendulum(l, g0, &err);
    assert_non_null(m);
    tlbf_sb_state *s = NULL;
    assert_int_equal(tlbf_sb_state_create(m, &s, &err), 0);
    assert_int_equal(tlbf_sb_set_q(m, s, &theta0, &err), 0);
    tlbf_sb_integrator_options opt = {1e-10, 0, 0};
    tlbf_sb_integrator *it = NULL;
    assert_int_equal(tlbf_sb_integrator_create(m, s, &opt, NULL, NULL, &it, &err), 0);
    const double T0 = 2 * M_PI * sqrt(l / g0);
    const double dt = 0.005;
    double tprev = 0, qprev = theta0, uprev = 0, first = -1, last = -1;
    int crossings = 0;
    for (int k = 1; k * dt <= 10 * T0; ++k) {
        const double t = k * dt;
        assert_int_equal(tlbf_sb_integrator_step_to(it, t, &err), 0);
        double q, u;
        tlbf_sb_get_q(m, s, &q);
        tlbf_sb_get_u(m, s, &u);
        if ((qprev > 0) != (q > 0)) {
            const double tc = tprev + hermite_root(qprev, uprev, q, u, t - tprev);
            if (first < 0) first = tc;
            last = tc;
            ++crossings;
        }
        tprev = t;
        qprev = q;
        uprev = u;
    }
    assert_true(crossings >= 19);
    const double T = 2 * (last - first) / (crossings - 1);
    /* exact large-amplitude period: T0 / AGM(1, cos(theta0/2)) */
    double a = 1, bb = cos(theta0 / 2);
    for (int i = 0; i < 10; ++i) {
        const double an = 0.5 * (a + bb);
        bb = sqrt(a * bb);
        a = an;
    }
    const double Texact = T0 / a;
    long steps = 0, evals = 0;
    tlbf_sb_integrator_stats(it, &steps, &evals);
    print_message("pendulum: %d crossings, period %.12f s, 2 pi sqrt(l/g) %.12f s: rel %.3g "
                  "(vs exact amplitude-corrected period %.3g); %ld steps, %ld evaluations\n",
                  crossings, T, T0, fabs(T - T0) / T0, fabs(T - Texact) / Texact, steps, evals);
    assert_near_rel(T, T0, 1e-6, 0.0);
    assert_near_rel(T, Texact, 1e-8, 0.0);
    assert_true(steps > 0 && evals >= steps);
    tlbf_sb_integrator_free(it);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

/* ----------------------------------------------------------- energy */

static tlbf_sb_model *chain5(tlbf_error *err)
{
    const double grav[3] = {0, -9.80665, 0};
    tlbf_sb_builder *b = NULL;
    if (tlbf_sb_builder_create(grav, &b, err)) return NULL;
    const double Ib[6] = {0.02, 0.018, 0.008, 0.001, 0.0, -0.0005};
    const double com[3] = {0.01, -0.2, 0.0};
    const tlbf_sb_joint_type types[5] = {TLBF_SB_GIMBAL, TLBF_SB_PIN, TLBF_SB_UNIVERSAL,
                                         TLBF_SB_PIN, TLBF_SB_BALL};
    int parent = 0;
    for (int i = 0; i < 5; ++i) {
        tlbf_sb_joint j =
            bm_joint(types[i], bm_xform(0.1 * i, -0.2, 0.3, 0, i ? -0.4 : 0, 0), bm_identity());
        char name[16];
        snprintf(name, sizeof name, "link%d", i + 1);
        int body, q0;
        if (tlbf_sb_add_body(b, name, 1.0 + 0.2 * i, com, Ib, parent, &j, &body, &q0, err)) {
            tlbf_sb_builder_free(b);
            return NULL;
        }
        parent = body;
    }
    tlbf_sb_model *m = NULL;
    if (tlbf_sb_build(b, &m, err)) return NULL;
    return m;
}

static void test_energy_conservation(void **state)
{
    (void)state;
    tlbf_error err = {0};
    tlbf_sb_model *m = chain5(&err);
    assert_non_null(m);
    const int n = tlbf_sb_nu(m);
    assert_int_equal(n, 3 + 1 + 2 + 1 + 3);
    tlbf_sb_state *s = NULL;
    assert_int_equal(tlbf_sb_state_create(m, &s, &err), 0);
    unsigned long long seed = 77;
    double q[NMAX], u[NMAX];
    for (int i = 0; i < n; ++i) {
        q[i] = bm_rand(&seed, -0.8, 0.8);
        u[i] = bm_rand(&seed, -2, 2);
    }
    assert_int_equal(tlbf_sb_set_q(m, s, q, &err), 0);
    assert_int_equal(tlbf_sb_set_u(m, s, u, &err), 0);
    double K0, V0;
    assert_int_equal(tlbf_sb_energy(m, s, &K0, &V0, &err), 0);
    const double E0 = K0 + V0;
    tlbf_sb_integrator_options opt = {1e-8, 0, 0};
    tlbf_sb_integrator *it = NULL;
    assert_int_equal(tlbf_sb_integrator_create(m, s, &opt, NULL, NULL, &it, &err), 0);
    double worst = 0, Kmax = K0;
    for (int k = 1; k <= 100; ++k) {
        assert_int_equal(tlbf_sb_integrator_step_to(it, 0.01 * k, &err), 0);
        double K, V;
        assert_int_equal(tlbf_sb_energy(m, s, &K, &V, &err), 0);
        if (fabs(K + V - E0) > worst) worst = fabs(K + V - E0);
        if (K > Kmax) Kmax = K;
    }
    assert_near(tlbf_sb_get_time(m, s), 1.0, 1e-12);
    print_message("5-link chain, 1 s at accuracy 1e-8: |E - E0| max %.3g J, relative to |E0| "
                  "= %.3g J: %.3g, relative to max kinetic energy %.3g J: %.3g\n",
                  worst, fabs(E0), worst / fabs(E0), Kmax, worst / Kmax);
    assert_near(worst, 0.0, 1e-6 * fabs(E0));
    assert_below(worst / Kmax, 1e-6);
    tlbf_sb_integrator_free(it);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

/* ------------------------------------------------- coupled chain, callbacks */

typedef struct pd_user {
    double q_goal[NMAX];
    double kp, kd;
    long calls;
} pd_user;

/* A PD law plus gravity compensation evaluated on the callback's view. */
static int pd_force(void *user, const tlbf_sb_model *m, tlbf_sb_state *view, double *tau)
{
    pd_user *p = (pd_user *)user;
    const int n = tlbf_sb_nu(m);
    double q[NMAX], u[NMAX], g[NMAX];
    tlbf_sb_get_q(m, view, q);
    tlbf_sb_get_u(m, view, u);
    if (tlbf_sb_gravity(m, view, g, NULL)) return TLBF_ESIMBODY;
    for (int i = 0; i < n; ++i)
        tau[i] = g[i] - p->kp * (q[i] - p->q_goal[i]) - p->kd * u[i];
    ++p->calls;
    return 0;
}

static void test_coupled_chain_keeps_couplings(void **state)
{
    (void)state;
    tlbf_error err = {0};
    tlbf_sb_model *m = NULL;
    tlbf_sb_state *s = NULL;
    unsigned long long seed = 2024;
    assert_int_equal(bm_chain13_state(5, &seed, &m, &s, &err), 0);
    const int n = tlbf_sb_nu(m), nc = tlbf_sb_nconstraints(m);
    pd_user p;
    memset(&p, 0, sizeof p);
    for (int i = 0; i < n; ++i)
        p.q_goal[i] = bm_rand(&seed, -0.5, 0.5);
    p.kp = 5;
    p.kd = 0.5;
    tlbf_sb_integrator_options opt = {1e-8, 1e-10, 0};
    tlbf_sb_integrator *it = NULL;
    assert_int_equal(tlbf_sb_integrator_create(m, s, &opt, pd_force, &p, &it, &err), 0);
    double worst_p = 0, worst_v = 0, q0[NMAX], q[NMAX];
    tlbf_sb_get_q(m, s, q0);
    for (int k = 1; k <= 50; ++k) {
        assert_int_equal(tlbf_sb_integrator_step_to(it, 0.02 * k, &err), 0);
        double phi[5], Phi[5 * NMAX], u[NMAX];
        assert_int_equal(tlbf_sb_constraint_errors(m, s, phi, &err), 0);
        assert_int_equal(tlbf_sb_constraint_jacobian(m, s, Phi, &err), 0);
        tlbf_sb_get_u(m, s, u);
        for (int r = 0; r < nc; ++r) {
            double v = 0;
            for (int j = 0; j < n; ++j)
                v += Phi[r + nc * j] * u[j];
            if (fabs(phi[r]) > worst_p) worst_p = fabs(phi[r]);
            if (fabs(v) > worst_v) worst_v = fabs(v);
        }
    }
    tlbf_sb_get_q(m, s, q);
    const double moved = bm_max_abs_diff(q, q0, n);
    long steps, evals;
    tlbf_sb_integrator_stats(it, &steps, &evals);
    print_message("coupled chain, 1 s: max |phi| %.3g, max |Phi u| %.3g, max |q - q0| %.3g, "
                  "%ld callback calls, %ld steps\n",
                  worst_p, worst_v, moved, p.calls, steps);
    assert_below(worst_p, 1e-9);
    assert_below(worst_v, 1e-9);
    assert_true(moved > 0.05); /* the callback really drove it */
    assert_true(p.calls > 10);
    tlbf_sb_integrator_free(it);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

static void test_gravity_compensation_holds_still(void **state)
{
    (void)state;
    tlbf_error err = {0};
    tlbf_sb_model *m = NULL;
    tlbf_sb_state *s = NULL;
    unsigned long long seed = 11;
    assert_int_equal(bm_chain13_state(5, &seed, &m, &s, &err), 0);
    const int n = tlbf_sb_nu(m);
    double zero[NMAX] = {0}, q0[NMAX], q[NMAX];
    assert_int_equal(tlbf_sb_set_u(m, s, zero, &err), 0);
    tlbf_sb_get_q(m, s, q0);
    /* with the couplings, tau = g is not the unique static torque, but it
     * is one: M udot - Phi^T lambda = 0 with Phi udot = 0 gives udot = 0 */
    pd_user p;
    memset(&p, 0, sizeof p);
    tlbf_sb_integrator_options opt = {1e-9, 1e-11, 0};
    tlbf_sb_integrator *it = NULL;
    assert_int_equal(tlbf_sb_integrator_create(m, s, &opt, pd_force, &p, &it, &err), 0);
    assert_int_equal(tlbf_sb_integrator_step_to(it, 1.0, &err), 0);
    tlbf_sb_get_q(m, s, q);
    const double moved = bm_max_abs_diff(q, q0, n);
    print_message("gravity-compensated coupled chain after 1 s: max |q - q0| %.3g\n", moved);
    assert_below(moved, 1e-9);
    tlbf_sb_integrator_free(it);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

/* An integrator started from a state that violates the couplings satisfies
 * them by moving the dependents only (Simbody's own projection would also
 * move the independent coordinates). */
static void test_integrator_start_projects_dependents(void **state)
{
    (void)state;
    tlbf_error err = {0};
    tlbf_sb_model *m = NULL;
    tlbf_sb_state *s = NULL;
    assert_int_equal(bm_chain13_state(5, NULL, &m, &s, &err), 0);
    double q[NMAX], q1[NMAX], phi[5];
    unsigned long long seed = 3;
    for (int i = 0; i < 13; ++i)
        q[i] = bm_rand(&seed, -0.8, 0.8);
    assert_int_equal(tlbf_sb_set_q(m, s, q, &err), 0);
    assert_int_equal(tlbf_sb_constraint_errors(m, s, phi, &err), 0);
    const double before = bm_max_abs(phi, 5);
    tlbf_sb_integrator_options opt = {1e-8, 1e-10, 0};
    tlbf_sb_integrator *it = NULL;
    assert_int_equal(tlbf_sb_integrator_create(m, s, &opt, NULL, NULL, &it, &err), 0);
    tlbf_sb_get_q(m, s, q1);
    assert_int_equal(tlbf_sb_constraint_errors(m, s, phi, &err), 0);
    const double after = bm_max_abs(phi, 5);
    double moved = 0;
    const int indep[8] = {0, 1, 2, 4, 6, 7, 8, 10};
    for (int k = 0; k < 8; ++k)
        moved = fmax(moved, fabs(q1[indep[k]] - q[indep[k]]));
    print_message("start: |phi| %.3g -> %.3g, independent coordinates moved by %.3g\n", before,
                  after, moved);
    assert_true(before > 0.1);
    assert_below(after, 1e-12);
    assert_below(moved, 1e-14); /* roundoff from Simbody's projection of a consistent state */
    tlbf_sb_integrator_free(it);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

typedef struct fail_user {
    long calls, fail_at;
    int code;
    int nan;
} fail_user;

static int failing_force(void *user, const tlbf_sb_model *m, tlbf_sb_state *view, double *tau)
{
    fail_user *f = (fail_user *)user;
    (void)m;
    (void)view;
    if (++f->calls >= f->fail_at) {
        if (f->nan) {
            tau[0] = NAN;
            return 0;
        }
        return f->code;
    }
    return 0;
}

static void test_callback_error_stops_integration(void **state)
{
    (void)state;
    tlbf_error err = {0};
    tlbf_sb_model *m = pendulum(1.0, 9.81, &err);
    assert_non_null(m);
    tlbf_sb_state *s = NULL;
    assert_int_equal(tlbf_sb_state_create(m, &s, &err), 0);
    const double q0 = 0.3;
    assert_int_equal(tlbf_sb_set_q(m, s, &q0, &err), 0);
    fail_user f = {0, 40, TLBF_EDIVERGED, 0};
    tlbf_sb_integrator_options opt = {1e-8, 0, 0};
    tlbf_sb_integrator *it = NULL;
    assert_int_equal(tlbf_sb_integrator_create(m, s, &opt, failing_force, &f, &it, &err), 0);
    const int rc = tlbf_sb_integrator_step_to(it, 5.0, &err);
    print_message("callback failure: rc %d, \"%s\"\n", rc, err.message);
    assert_int_equal(rc, TLBF_EDIVERGED);
    assert_int_equal(err.code, TLBF_EDIVERGED);
    assert_non_null(strstr(err.message, "callback"));
    assert_int_equal(f.calls, 40); /* stopped at the failing call */
    /* the integrator refuses to continue; the state is still usable */
    assert_int_equal(tlbf_sb_integrator_step_to(it, 6.0, &err), TLBF_EINVAL);
    double M;
    assert_int_equal(tlbf_sb_mass_matrix(m, s, &M, &err), 0);
    assert_near(M, 1.0, 1e-14); /* point mass at l = 1 */
    tlbf_sb_integrator_free(it);

    /* NaN generalized forces are caught too */
    fail_user g = {0, 5, 0, 1};
    assert_int_equal(tlbf_sb_integrator_create(m, s, &opt, failing_force, &g, &it, &err), 0);
    assert_int_equal(tlbf_sb_integrator_step_to(it, 1.0, &err), TLBF_ENUMERIC);
    tlbf_sb_integrator_free(it);

    /* a failure during initialization (first evaluation) */
    fail_user h = {0, 1, -42, 0};
    it = NULL;
    assert_int_equal(tlbf_sb_integrator_create(m, s, &opt, failing_force, &h, &it, &err), -42);
    assert_null(it);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

/* ------------------------------------------------------------- threads */

typedef struct run_args {
    const tlbf_sb_model *m;
    int with_force;
    double q_end[NMAX];
    int rc;
} run_args;

static void *run_one(void *arg)
{
    run_args *a = (run_args *)arg;
    tlbf_error err = {0};
    tlbf_sb_state *s = NULL;
    a->rc = tlbf_sb_state_create(a->m, &s, &err);
    if (a->rc) return NULL;
    unsigned long long seed = 5150;
    a->rc = bm_random_state(a->m, s, &seed, &err);
    pd_user p;
    memset(&p, 0, sizeof p);
    p.kp = 3;
    p.kd = 0.3;
    tlbf_sb_integrator_options opt = {1e-7, 0, 0};
    tlbf_sb_integrator *it = NULL;
    if (!a->rc)
        a->rc = tlbf_sb_integrator_create(a->m, s, &opt, a->with_force ? pd_force : NULL, &p, &it,
                                          &err);
    if (!a->rc) a->rc = tlbf_sb_integrator_step_to(it, 0.3, &err);
    tlbf_sb_get_q(a->m, s, a->q_end);
    tlbf_sb_integrator_free(it);
    tlbf_sb_state_free(s);
    return NULL;
}

static void test_two_threads_match_serial(void **state)
{
    (void)state;
    tlbf_error err = {0};
    tlbf_sb_model *m = NULL;
    assert_int_equal(bm_build_chain13(5, &m, &err), 0);
    run_args serial[2] = {{m, 1, {0}, 0}, {m, 0, {0}, 0}};
    run_args par[2] = {{m, 1, {0}, 0}, {m, 0, {0}, 0}};
    run_one(&serial[0]);
    run_one(&serial[1]);
    /* Several rounds: Simbody's own GeneralForceSubsystem raced in most
     * rounds (the bridge therefore has its own force subsystem). */
    for (int round = 0; round < 4; ++round) {
        pthread_t th[2];
        for (int i = 0; i < 2; ++i)
            assert_int_equal(pthread_create(&th[i], NULL, run_one, &par[i]), 0);
        for (int i = 0; i < 2; ++i)
            assert_int_equal(pthread_join(th[i], NULL), 0);
        for (int i = 0; i < 2; ++i) {
            assert_int_equal(serial[i].rc, 0);
            assert_int_equal(par[i].rc, 0);
            assert_memory_equal(serial[i].q_end, par[i].q_end, sizeof(double) * 13);
        }
    }
    /* and the force made a difference, so each thread used its own callback */
    assert_true(fabs(serial[0].q_end[0] - serial[1].q_end[0]) > 1e-6);
    tlbf_sb_model_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pendulum_period),
        cmocka_unit_test(test_energy_conservation),
        cmocka_unit_test(test_coupled_chain_keeps_couplings),
        cmocka_unit_test(test_gravity_compensation_holds_still),
        cmocka_unit_test(test_integrator_start_projects_dependents),
        cmocka_unit_test(test_callback_error_stops_integration),
        cmocka_unit_test(test_two_threads_match_serial),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
