/* test_bridge.c - the Simbody bridge's dynamics quantities against
 * independent references (docs/bridge.md, what must hold at bridge level):
 *   - udot, lambda from the bridge's M, b, g, Phi, Phidot u through a KKT
 *     solve (LAPACKE) vs Simbody's own forward dynamics;
 *   - station and frame Jacobians vs central finite differences of station
 *     positions / orientations; J udot + Jdot u vs FD of station velocity;
 *   - M vs columns of inverse-dynamics differences; g vs FD of the potential
 *     energy; Phi vs FD of phi; Phidot u vs FD of Phi u along the motion.
 * Uses only the C API. */
#include "test_bridge_models.h"
#include "tlbf_test_util.h"

#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#define NMAX 13

/* ------------------------------------------------------------ KKT check */

static void test_kkt_matches_forward_dynamics(void **state)
{
    (void)state;
    tlbf_error err = {0};
    tlbf_sb_model *m = NULL;
    tlbf_sb_state *s = NULL;
    assert_int_equal(bm_chain13_state(5, NULL, &m, &s, &err), 0);
    const int n = tlbf_sb_nu(m), nc = tlbf_sb_nconstraints(m);
    assert_int_equal(n, 13);
    assert_int_equal(tlbf_sb_nq(m), 13);
    assert_int_equal(nc, 5);
    unsigned long long seed = 12345;
    double worst_udot = 0, worst_lambda = 0;
    for (int trial = 0; trial < 20; ++trial) {
        assert_int_equal(bm_random_state(m, s, &seed, &err), 0);
        double tau[NMAX], M[NMAX * NMAX], b[NMAX], g[NMAX], Phi[5 * NMAX], bias[5], phi[5];
        for (int i = 0; i < n; ++i)
            tau[i] = bm_rand(&seed, -5, 5);
        assert_int_equal(tlbf_sb_constraint_errors(m, s, phi, &err), 0);
        assert_below(bm_max_abs(phi, nc), 1e-13);
        assert_int_equal(tlbf_sb_mass_matrix(m, s, M, &err), 0);
        assert_int_equal(tlbf_sb_coriolis(m, s, b, &err), 0);
        assert_int_equal(tlbf_sb_gravity(m, s, g, &err), 0);
        assert_int_equal(tlbf_sb_constraint_jacobian(m, s, Phi, &err), 0);
        assert_int_equal(tlbf_sb_constraint_bias(m, s, bias, &err), 0);
        /* [M -Phi^T; Phi 0] [udot; lambda] = [tau - b - g; -Phidot u] */
        const int N = n + nc;
        double K[(NMAX + 5) * (NMAX + 5)], rhs[NMAX + 5];
        lapack_int ipiv[NMAX + 5];
        memset(K, 0, sizeof K);
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i)
                K[i + N * j] = M[i + n * j];
        for (int r = 0; r < nc; ++r)
            for (int j = 0; j < n; ++j) {
                K[(n + r) + N * j] = Phi[r + nc * j];
                K[j + N * (n + r)] = -Phi[r + nc * j];
            }
        for (int i = 0; i < n; ++i)
            rhs[i] = tau[i] - b[i] - g[i];
        for (int r = 0; r < nc; ++r)
            rhs[n + r] = -bias[r];
        assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, N, 1, K, N, ipiv, rhs, N), 0);
        double udot[NMAX], lambda[5];
        assert_int_equal(tlbf_sb_forward_dynamics(m, s, tau, udot, lambda, &err), 0);
        const double du = tlbf_test_rel_diff(rhs, udot, (size_t)n, 1.0);
        const double dl = tlbf_test_rel_diff(rhs + n, lambda, (size_t)nc, 1.0);
        if (du > worst_udot) worst_udot = du;
        if (dl > worst_lambda) worst_lambda = dl;
    }
    print_message("KKT vs Simbody forward dynamics (20 random states): udot rel %.3g, "
                  "lambda rel %.3g\n",
                  worst_udot, worst_lambda);
    assert_below(worst_udot, 1e-10);
    assert_below(worst_lambda, 1e-10);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

/* Signs: with no couplings and tau = g, the chain is in static equilibrium
 * (udot = 0 at u = 0), which fixes the sign of g independently of M. */
static void test_gravity_compensation(void **state)
{
    (void)state;
    tlbf_error err = {0};
    tlbf_sb_model *m = NULL;
    tlbf_sb_state *s = NULL;
    unsigned long long seed = 99;
    assert_int_equal(bm_chain13_state(0, &seed, &m, &s, &err), 0);
    double zero[NMAX] = {0}, g[NMAX], udot[NMAX];
    assert_int_equal(tlbf_sb_set_u(m, s, zero, &err), 0);
    assert_int_equal(tlbf_sb_gravity(m, s, g, &err), 0);
    assert_true(bm_max_abs(g, 13) > 0.1);
    assert_int_equal(tlbf_sb_forward_dynamics(m, s, g, udot, NULL, &err), 0);
    print_message("tau = g holds the chain: |udot| = %.3g\n", bm_max_abs(udot, 13));
    assert_below(bm_max_abs(udot, 13), 1e-10);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

/* ------------------------------------------------------- M and g checks */

static void test_mass_matrix_from_inverse_dynamics(void **state)
{
    (void)state;
    tlbf_error err = {0};
    tlbf_sb_model *m = NULL;
    tlbf_sb_state *s = NULL;
    assert_int_equal(bm_chain13_state(5, NULL, &m, &s, &err), 0);
    const int n = tlbf_sb_nu(m);
    unsigned long long seed = 777;
    double worst = 0, worst_sym = 0;
    for (int trial = 0; trial < 5; ++trial) {
        assert_int_equal(bm_random_state(m, s, &seed, &err), 0);
        double M[NMAX * NMAX], base[NMAX], col[NMAX], e[NMAX] = {0}, b[NMAX], g[NMAX];
        assert_int_equal(tlbf_sb_mass_matrix(m, s, M, &err), 0);
        assert_int_equal(tlbf_sb_inverse_dynamics(m, s, e, base, &err), 0);
        /* ID(0) = b + g */
        assert_int_equal(tlbf_sb_coriolis(m, s, b, &err), 0);
        assert_int_equal(tlbf_sb_gravity(m, s, g, &err), 0);
        for (int i = 0; i < n; ++i)
            col[i] = b[i] + g[i];
        assert_below(tlbf_test_rel_diff(col, base, (size_t)n, 1.0), 1e-13);
        for (int j = 0; j < n; ++j) {
            e[j] = 1.0;
            assert_int_equal(tlbf_sb_inverse_dynamics(m, s, e, col, &err), 0);
            e[j] = 0.0;
            for (int i = 0; i < n; ++i) {
                const double d = fabs((col[i] - base[i]) - M[i + n * j]);
                if (d > worst) worst = d;
                const double a = fabs(M[i + n * j] - M[j + n * i]);
                if (a > worst_sym) worst_sym = a;
            }
        }
    }
    print_message("M vs inverse-dynamics columns: max |diff| %.3g, asymmetry %.3g\n", worst,
                  worst_sym);
    assert_below(worst, 1e-12);
    assert_below(worst_sym, 1e-13);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

static void test_gravity_is_gradient_of_potential(void **state)
{
    (void)state;
    tlbf_error err = {0};
    tlbf_sb_model *m = NULL;
    tlbf_sb_state *s = NULL;
    assert_int_equal(bm_chain13_state(0, NULL, &m, &s, &err), 0);
    const int n = tlbf_sb_nu(m);
    unsigned long long seed = 4242;
    double worst = 0;
    for (int trial = 0; trial < 5; ++trial) {
        assert_int_equal(bm_random_state(m, s, &seed, &err), 0);
        double q[NMAX], g[NMAX], fd[NMAX];
        tlbf_sb_get_q(m, s, q);
        assert_int_equal(tlbf_sb_gravity(m, s, g, &err), 0);
        const double h = 1e-5;
        for (int j = 0; j < n; ++j) {
            double Vp, Vm, qj = q[j];
            q[j] = qj + h;
            assert_int_equal(tlbf_sb_set_q(m, s, q, &err), 0);
            assert_int_equal(tlbf_sb_energy(m, s, NULL, &Vp, &err), 0);
            q[j] = qj - h;
            assert_int_equal(tlbf_sb_set_q(m, s, q, &err), 0);
            assert_int_equal(tlbf_sb_energy(m, s, NULL, &Vm, &err), 0);
            q[j] = qj;
            fd[j] = (Vp - Vm) / (2 * h);
        }
        assert_int_equal(tlbf_sb_set_q(m, s, q, &err), 0);
        const double d = tlbf_test_rel_diff(g, fd, (size_t)n, 1.0);
        if (d > worst) worst = d;
    }
    print_message("g vs FD of potential energy: rel %.3g\n", worst);
    assert_below(worst, 1e-8);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

/* Phi vs FD of phi (all joints of the chain have u = qdot), and Phidot u
 * vs the FD time derivative of Phi u along q(t) = q + t u. */
static void test_constraint_jacobian_and_bias(void **state)
{
    (void)state;
    tlbf_error err = {0};
    tlbf_sb_model *m = NULL;
    tlbf_sb_state *s = NULL;
    assert_int_equal(bm_chain13_state(5, NULL, &m, &s, &err), 0);
    const int n = tlbf_sb_nu(m), nc = tlbf_sb_nconstraints(m);
    unsigned long long seed = 31337;
    double worst_J = 0, worst_b = 0;
    for (int trial = 0; trial < 5; ++trial) {
        assert_int_equal(bm_random_state(m, s, &seed, &err), 0);
        double q[NMAX], u[NMAX], Phi[5 * NMAX], bias[5], pp[5], pm[5];
        tlbf_sb_get_q(m, s, q);
        tlbf_sb_get_u(m, s, u);
        assert_int_equal(tlbf_sb_constraint_jacobian(m, s, Phi, &err), 0);
        assert_int_equal(tlbf_sb_constraint_bias(m, s, bias, &err), 0);
        const double h = 1e-6;
        for (int j = 0; j < n; ++j) {
            const double qj = q[j];
            q[j] = qj + h;
            assert_int_equal(tlbf_sb_set_q(m, s, q, &err), 0);
            assert_int_equal(tlbf_sb_constraint_errors(m, s, pp, &err), 0);
            q[j] = qj - h;
            assert_int_equal(tlbf_sb_set_q(m, s, q, &err), 0);
            assert_int_equal(tlbf_sb_constraint_errors(m, s, pm, &err), 0);
            q[j] = qj;
            for (int r = 0; r < nc; ++r) {
                const double d = fabs((pp[r] - pm[r]) / (2 * h) - Phi[r + nc * j]);
                if (d > worst_J) worst_J = d;
            }
        }
        /* d/dt (Phi(q + t u) u) at t = 0 */
        const double ht = 1e-5;
        double qp[NMAX], Pp[5 * NMAX], Pm[5 * NMAX];
        for (int i = 0; i < n; ++i)
            qp[i] = q[i] + ht * u[i];
        assert_int_equal(tlbf_sb_set_q(m, s, qp, &err), 0);
        assert_int_equal(tlbf_sb_constraint_jacobian(m, s, Pp, &err), 0);
        for (int i = 0; i < n; ++i)
            qp[i] = q[i] - ht * u[i];
        assert_int_equal(tlbf_sb_set_q(m, s, qp, &err), 0);
        assert_int_equal(tlbf_sb_constraint_jacobian(m, s, Pm, &err), 0);
        for (int r = 0; r < nc; ++r) {
            double fd = 0;
            for (int j = 0; j < n; ++j)
                fd += (Pp[r + nc * j] - Pm[r + nc * j]) / (2 * ht) * u[j];
            const double d = fabs(fd - bias[r]);
            if (d > worst_b) worst_b = d;
        }
        assert_int_equal(tlbf_sb_set_q(m, s, q, &err), 0);
    }
    print_message("Phi vs FD of phi: %.3g; Phidot u vs FD: %.3g\n", worst_J, worst_b);
    assert_below(worst_J, 1e-8);
    assert_below(worst_b, 1e-7);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

/* -------------------------------------------------------- task Jacobians */

/* omega such that dR = [omega]x R: the vee of the skew part of dR R^T. */
static void angular_from_dR(const double Rp[9], const double Rm[9], const double R[9], double h,
                            double w[3])
{
    double W[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double sum = 0;
            for (int k = 0; k < 3; ++k)
                sum += (Rp[i + 3 * k] - Rm[i + 3 * k]) / (2 * h) * R[j + 3 * k];
            W[i + 3 * j] = sum;
        }
    w[0] = 0.5 * (W[2 + 3 * 1] - W[1 + 3 * 2]);
    w[1] = 0.5 * (W[0 + 3 * 2] - W[2 + 3 * 0]);
    w[2] = 0.5 * (W[1 + 3 * 0] - W[0 + 3 * 1]);
}

/* Station and frame Jacobians of every body of m (whose joints all have
 * u = qdot) against central differences; J udot + Jdot u against the FD of
 * the station/frame velocity along the motion. */
static void check_jacobians(tlbf_sb_model *m, const char *label)
{
    tlbf_error err = {0};
    const int n = tlbf_sb_nu(m), nb = tlbf_sb_nbodies(m);
    tlbf_sb_state *s = NULL;
    assert_int_equal(tlbf_sb_state_create(m, &s, &err), 0);
    unsigned long long seed = 2718;
    const double station[3] = {0.03, -0.2, 0.05};
    double worst_Js = 0, worst_Jf = 0, worst_acc = 0, worst_fracc = 0, worst_v = 0;
    for (int trial = 0; trial < 4; ++trial) {
        assert_int_equal(bm_random_state(m, s, &seed, &err), 0);
        double q[NMAX], u[NMAX], udot[NMAX], tau[NMAX];
        tlbf_sb_get_q(m, s, q);
        tlbf_sb_get_u(m, s, u);
        for (int i = 0; i < n; ++i)
            tau[i] = bm_rand(&seed, -2, 2);
        assert_int_equal(tlbf_sb_forward_dynamics(m, s, tau, udot, NULL, &err), 0);
        for (int body = 1; body < nb; ++body) {
            double Js[3 * NMAX], Jf[6 * NMAX], bs[3], bf[6];
            tlbf_sb_transform X;
            assert_int_equal(tlbf_sb_station_jacobian(m, s, body, station, Js, bs, &err), 0);
            assert_int_equal(tlbf_sb_frame_jacobian(m, s, body, station, Jf, bf, &err), 0);
            assert_int_equal(tlbf_sb_body_pose(m, s, body, &X, &err), 0);
            /* station velocity = J u */
            double v[3];
            assert_int_equal(tlbf_sb_station_velocity(m, s, body, station, v, &err), 0);
            for (int i = 0; i < 3; ++i) {
                double Ju = 0;
                for (int j = 0; j < n; ++j)
                    Ju += Js[i + 3 * j] * u[j];
                if (fabs(Ju - v[i]) > worst_v) worst_v = fabs(Ju - v[i]);
            }
            const double h = 1e-6;
            for (int j = 0; j < n; ++j) {
                double pp[3], pm[3], qj = q[j];
                tlbf_sb_transform Xp, Xm;
                q[j] = qj + h;
                assert_int_equal(tlbf_sb_set_q(m, s, q, &err), 0);
                assert_int_equal(tlbf_sb_station_position(m, s, body, station, pp, &err), 0);
                assert_int_equal(tlbf_sb_body_pose(m, s, body, &Xp, &err), 0);
                q[j] = qj - h;
                assert_int_equal(tlbf_sb_set_q(m, s, q, &err), 0);
                assert_int_equal(tlbf_sb_station_position(m, s, body, station, pm, &err), 0);
                assert_int_equal(tlbf_sb_body_pose(m, s, body, &Xm, &err), 0);
                q[j] = qj;
                double w[3];
                angular_from_dR(Xp.R, Xm.R, X.R, h, w);
                for (int i = 0; i < 3; ++i) {
                    const double fd = (pp[i] - pm[i]) / (2 * h);
                    const double ds = fabs(fd - Js[i + 3 * j]);
                    if (ds > worst_Js) worst_Js = ds;
                    const double dfl = fabs(fd - Jf[3 + i + 6 * j]);
                    const double dfa = fabs(w[i] - Jf[i + 6 * j]);
                    if (dfl > worst_Jf) worst_Jf = dfl;
                    if (dfa > worst_Jf) worst_Jf = dfa;
                }
            }
            /* J udot + Jdot u vs FD of the station velocity along the motion:
             * q(t) = q + t u + t^2/2 udot, u(t) = u + t udot. */
            const double ht = 2e-6;
            double qs[NMAX], us[NMAX], vp[3], vm[3], wp[6], wm[6];
            for (int sign = -1; sign <= 1; sign += 2) {
                for (int i = 0; i < n; ++i) {
                    qs[i] = q[i] + sign * ht * u[i] + 0.5 * ht * ht * udot[i];
                    us[i] = u[i] + sign * ht * udot[i];
                }
                assert_int_equal(tlbf_sb_set_q(m, s, qs, &err), 0);
                assert_int_equal(tlbf_sb_set_u(m, s, us, &err), 0);
                double Jl[6 * NMAX];
                assert_int_equal(tlbf_sb_frame_jacobian(m, s, body, station, Jl, NULL, &err), 0);
                double *V = sign > 0 ? wp : wm;
                for (int i = 0; i < 6; ++i) {
                    V[i] = 0;
                    for (int j = 0; j < n; ++j)
                        V[i] += Jl[i + 6 * j] * us[j];
                }
                assert_int_equal(
                    tlbf_sb_station_velocity(m, s, body, station, sign > 0 ? vp : vm, &err), 0);
            }
            assert_int_equal(tlbf_sb_set_q(m, s, q, &err), 0);
            assert_int_equal(tlbf_sb_set_u(m, s, u, &err), 0);
            for (int i = 0; i < 3; ++i) {
                double a = bs[i];
                for (int j = 0; j < n; ++j)
                    a += Js[i + 3 * j] * udot[j];
                const double d = fabs(a - (vp[i] - vm[i]) / (2 * ht)) / fmax(1.0, fabs(a));
                if (d > worst_acc) worst_acc = d;
            }
            for (int i = 0; i < 6; ++i) {
                double a = bf[i];
                for (int j = 0; j < n; ++j)
                    a += Jf[i + 6 * j] * udot[j];
                const double d = fabs(a - (wp[i] - wm[i]) / (2 * ht)) / fmax(1.0, fabs(a));
                if (d > worst_fracc) worst_fracc = d;
            }
        }
        /* the udot of this state must be restored for the next body: it is,
         * since forward dynamics was computed before the loop */
    }
    print_message("%s: station J vs FD %.3g, frame J vs FD %.3g, J u vs velocity %.3g, "
                  "J udot + Jdot u vs FD (relative to max(1, |a|)): station %.3g, frame %.3g\n",
                  label, worst_Js, worst_Jf, worst_v, worst_acc, worst_fracc);
    assert_below(worst_Js, 1e-7);
    assert_below(worst_Jf, 1e-7);
    assert_below(worst_v, 1e-13);
    assert_below(worst_acc, 1e-6);
    assert_below(worst_fracc, 1e-6);
    tlbf_sb_state_free(s);
}

static void test_jacobians_against_finite_differences(void **state)
{
    (void)state;
    tlbf_error err = {0};
    tlbf_sb_model *m = NULL;
    assert_int_equal(bm_build_chain13(0, &m, &err), 0);
    check_jacobians(m, "13-coordinate chain");
    tlbf_sb_model_free(m);
}

/* An OpenSim-style knee: one coordinate drives the flexion and, through
 * splines, both translations of the tibia (the walker-knee pattern), plus a
 * two-coordinate function joint whose rotations are driven in reverse
 * order (x by m1, z by m0) and a translation by both. */
static void test_knee_like_function_joints(void **state)
{
    (void)state;
    tlbf_error err = {0};
    const double grav[3] = {0, -9.81, 0};
    tlbf_sb_builder *b = NULL;
    assert_int_equal(tlbf_sb_builder_create(grav, &b, &err), 0);
    bm_functions F;
    memset(&F, 0, sizeof F);
    const double one = 1.0, Ib[6] = {0.05, 0.01, 0.05, 0, 0, 0}, com[3] = {0, -0.2, 0};
    tlbf_sb_joint hip = bm_joint(TLBF_SB_GIMBAL, bm_identity(), bm_identity());
    int body, q0;
    assert_int_equal(tlbf_sb_add_body(b, "femur", 8.0, com, Ib, 0, &hip, &body, &q0, &err), 0);
    tlbf_sb_joint knee = bm_joint(TLBF_SB_FUNCTION, bm_xform(0, 0, 0, 0, -0.4, 0), bm_identity());
    knee.n_mobilities = 1;
    bm_axis(&knee, 2, 2, bm_linear(&F, 1, &one, 0.0), 1, 0, 0);
    bm_axis(&knee, 3, 0, bm_spline(&F, TLBF_FN_NATURAL_CUBIC_SPLINE, 0.01, 1.3, 0.004), 1, 0, 0);
    bm_axis(&knee, 4, 1, bm_spline(&F, TLBF_FN_SIMM_SPLINE, 0.02, 0.8, -0.003), 1, 0, 0);
    assert_int_equal(tlbf_sb_add_body(b, "tibia", 3.5, com, Ib, body, &knee, &body, &q0, &err), 0);
    assert_int_equal(q0, 3);
    tlbf_sb_joint two = bm_joint(TLBF_SB_FUNCTION, bm_xform(0.1, 0, 0, 0, -0.4, 0), bm_identity());
    two.n_mobilities = 2;
    const double s2[2] = {0.3, -0.2};
    bm_axis(&two, 0, 0, bm_linear(&F, 1, &one, 0.0), 1, 1, 0);
    bm_axis(&two, 1, 1, bm_spline(&F, TLBF_FN_NATURAL_CUBIC_SPLINE, 0.4, 1.0, 0.1), 1, 1, 0);
    bm_axis(&two, 2, 2, bm_linear(&F, 1, &one, 0.0), 1, 0, 0);
    bm_axis(&two, 5, 2, bm_linear(&F, 2, s2, 0.01), 2, 0, 1);
    assert_int_equal(tlbf_sb_add_body(b, "foot", 1.2, com, Ib, body, &two, &body, &q0, &err), 0);
    tlbf_sb_model *m = NULL;
    assert_int_equal(tlbf_sb_build(b, &m, &err), 0);
    bm_functions_free(&F);
    assert_int_equal(tlbf_sb_nq(m), 6);
    check_jacobians(m, "knee-like joints");
    tlbf_sb_model_free(m);
}

/* Ball and free joints use Euler angles (nq == nu) and u is an angular
 * velocity: J u must still equal the station velocity, and M from inverse
 * dynamics must match. */
static void test_ball_and_free_joints(void **state)
{
    (void)state;
    tlbf_error err = {0};
    const double grav[3] = {0, 0, -9.81};
    tlbf_sb_builder *b = NULL;
    assert_int_equal(tlbf_sb_builder_create(grav, &b, &err), 0);
    const double Ib[6] = {0.03, 0.02, 0.025, 0.001, 0, -0.002};
    const double c[3] = {0.05, 0.1, -0.2};
    int body, q0;
    tlbf_sb_joint j = bm_joint(TLBF_SB_FREE, bm_identity(), bm_identity());
    assert_int_equal(tlbf_sb_add_body(b, "free", 2.0, c, Ib, 0, &j, &body, &q0, &err), 0);
    assert_int_equal(q0, 0);
    j = bm_joint(TLBF_SB_BALL, bm_xform(0, 0, 0, 0.1, 0, -0.4), bm_xform(0, 0, 0, 0, 0, 0.1));
    assert_int_equal(tlbf_sb_add_body(b, "ball", 1.0, c, Ib, body, &j, &body, &q0, &err), 0);
    assert_int_equal(q0, 6);
    j = bm_joint(TLBF_SB_WELD, bm_xform(0.3, 0, 0, 0, 0, -0.3), bm_identity());
    assert_int_equal(tlbf_sb_add_body(b, "welded", 0.5, c, Ib, body, &j, &body, &q0, &err), 0);
    tlbf_sb_model *m = NULL;
    if (tlbf_sb_build(b, &m, &err)) print_message("%s\n", err.message);
    assert_non_null(m);
    assert_int_equal(tlbf_sb_nq(m), 9);
    assert_int_equal(tlbf_sb_nu(m), 9);
    int fq, nq;
    assert_int_equal(tlbf_sb_body_coordinates(m, 2, &fq, &nq), 0);
    assert_int_equal(fq, 6);
    assert_int_equal(nq, 3);
    assert_int_equal(tlbf_sb_body_coordinates(m, 3, &fq, &nq), 0);
    assert_int_equal(nq, 0);
    assert_string_equal(tlbf_sb_body_name(m, 3), "welded");
    tlbf_sb_state *s = NULL;
    assert_int_equal(tlbf_sb_state_create(m, &s, &err), 0);
    unsigned long long seed = 5;
    double q[9], u[9], J[27], v[3], M[81], base[9], col[9], e[9] = {0};
    for (int i = 0; i < 9; ++i) {
        q[i] = bm_rand(&seed, -1, 1);
        u[i] = bm_rand(&seed, -1, 1);
    }
    assert_int_equal(tlbf_sb_set_q(m, s, q, &err), 0);
    assert_int_equal(tlbf_sb_set_u(m, s, u, &err), 0);
    const double st[3] = {0.1, 0.2, 0.3};
    assert_int_equal(tlbf_sb_station_jacobian(m, s, 3, st, J, NULL, &err), 0);
    assert_int_equal(tlbf_sb_station_velocity(m, s, 3, st, v, &err), 0);
    double worst = 0;
    for (int i = 0; i < 3; ++i) {
        double Ju = 0;
        for (int k = 0; k < 9; ++k)
            Ju += J[i + 3 * k] * u[k];
        if (fabs(Ju - v[i]) > worst) worst = fabs(Ju - v[i]);
    }
    assert_below(worst, 1e-13);
    assert_int_equal(tlbf_sb_mass_matrix(m, s, M, &err), 0);
    assert_int_equal(tlbf_sb_inverse_dynamics(m, s, e, base, &err), 0);
    double worstM = 0;
    for (int k = 0; k < 9; ++k) {
        e[k] = 1;
        assert_int_equal(tlbf_sb_inverse_dynamics(m, s, e, col, &err), 0);
        e[k] = 0;
        for (int i = 0; i < 9; ++i)
            if (fabs(col[i] - base[i] - M[i + 9 * k]) > worstM)
                worstM = fabs(col[i] - base[i] - M[i + 9 * k]);
    }
    /* qdot = N u: moving q along qdot moves the station with velocity J u */
    double qd[9], pp[3], pm[3], qs[9], worstN = 0;
    assert_int_equal(tlbf_sb_qdot(m, s, NULL, qd, &err), 0);
    const double h = 1e-6;
    for (int sgn = -1; sgn <= 1; sgn += 2) {
        for (int i = 0; i < 9; ++i)
            qs[i] = q[i] + sgn * h * qd[i];
        assert_int_equal(tlbf_sb_set_q(m, s, qs, &err), 0);
        assert_int_equal(tlbf_sb_station_position(m, s, 3, st, sgn > 0 ? pp : pm, &err), 0);
    }
    for (int i = 0; i < 3; ++i)
        if (fabs((pp[i] - pm[i]) / (2 * h) - v[i]) > worstN)
            worstN = fabs((pp[i] - pm[i]) / (2 * h) - v[i]);
    double qd_ball = 0;
    for (int i = 6; i < 9; ++i)
        qd_ball += fabs(qd[i] - u[i]);
    print_message("ball/free: J u vs velocity %.3g, M vs ID %.3g, FD along N u vs J u %.3g "
                  "(|qdot - u| on the ball %.3g)\n",
                  worst, worstM, worstN, qd_ball);
    assert_below(worstM, 1e-12);
    assert_below(worstN, 1e-8);
    assert_true(qd_ball > 1e-3); /* Euler rates really differ from omega */
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

/* The state handle: copy keeps q, u, t; defaults are zero. */
static void test_state_lifecycle(void **state)
{
    (void)state;
    tlbf_error err = {0};
    tlbf_sb_model *m = NULL;
    tlbf_sb_state *s = NULL, *c = NULL;
    assert_int_equal(bm_chain13_state(5, NULL, &m, &s, &err), 0);
    double q[NMAX], u[NMAX], q2[NMAX], u2[NMAX];
    tlbf_sb_get_q(m, s, q);
    tlbf_sb_get_u(m, s, u);
    assert_true(bm_max_abs(q, 13) == 0 && bm_max_abs(u, 13) == 0);
    assert_true(tlbf_sb_get_time(m, s) == 0);
    unsigned long long seed = 8;
    assert_int_equal(bm_random_state(m, s, &seed, &err), 0);
    assert_int_equal(tlbf_sb_set_time(m, s, 1.25, &err), 0);
    assert_int_equal(tlbf_sb_state_copy(m, s, &c, &err), 0);
    tlbf_sb_get_q(m, s, q);
    tlbf_sb_get_u(m, s, u);
    tlbf_sb_get_q(m, c, q2);
    tlbf_sb_get_u(m, c, u2);
    assert_memory_equal(q, q2, sizeof(double) * 13);
    assert_memory_equal(u, u2, sizeof(double) * 13);
    assert_true(tlbf_sb_get_time(m, c) == 1.25);
    /* project_couplings moved only the dependents: q0 is as drawn */
    double phi[5];
    assert_int_equal(tlbf_sb_constraint_errors(m, c, phi, &err), 0);
    assert_below(bm_max_abs(phi, 5), 1e-14);
    tlbf_sb_state_free(c);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_kkt_matches_forward_dynamics),
        cmocka_unit_test(test_gravity_compensation),
        cmocka_unit_test(test_mass_matrix_from_inverse_dynamics),
        cmocka_unit_test(test_gravity_is_gradient_of_potential),
        cmocka_unit_test(test_constraint_jacobian_and_bias),
        cmocka_unit_test(test_jacobians_against_finite_differences),
        cmocka_unit_test(test_knee_like_function_joints),
        cmocka_unit_test(test_ball_and_free_joints),
        cmocka_unit_test(test_state_lifecycle),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
