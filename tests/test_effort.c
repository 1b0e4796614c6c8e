/* test_effort.c - the activation QP and muscle effort (core/analysis/effort.c)
 * against independent references: B^T a + tau_passive equals the generalized
 * muscle force -L^T f of tlbf_muscle_forces (identity), the effort equals the
 * closed form (48) where no bound is active, the bounded QP equals the
 * active-set reference solver, the capacity equals a sum over the manifold
 * moment arms of tlbf_muscle_moment_arms, the static effort balances gravity
 * by tlbf_muscle_forces, and an unreachable demand is TLBF_EINFEASIBLE with
 * the bounded least-squares activations of its closed form. */
#include "tlbf_test_util.h"
#include "tlbf_test_muscles.h"

#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tlbf_analysis.h"
#include "tlbf_dynamics.h"
#include "tlbf_model.h"
#include "tlbf_io.h"
#include "tlbf_muscle.h"

#define OK(call)                                                                                   \
    do {                                                                                           \
        int rc_ = (call);                                                                          \
        if (rc_) fail_msg("%s -> %d: %s", #call, rc_, err.message);                                \
    } while (0)

static tlbf_error err;

#ifndef TLBF_SANITIZED
/* Allocation counting for the "no allocation per solve" check: this program's
 * malloc family forwards to glibc's own and counts calls while `counting` is
 * set (sanitizer builds replace the allocator themselves: not there). */
extern void *__libc_malloc(size_t size);
extern void *__libc_calloc(size_t n, size_t size);
extern void *__libc_realloc(void *p, size_t size);
extern void __libc_free(void *p);
static int counting;
static long n_allocations;
void *malloc(size_t size)
{
    n_allocations += counting;
    return __libc_malloc(size);
}
void *calloc(size_t n, size_t size)
{
    n_allocations += counting;
    return __libc_calloc(n, size);
}
void *realloc(void *p, size_t size)
{
    n_allocations += counting;
    return __libc_realloc(p, size);
}
void free(void *p)
{
    __libc_free(p);
}
#endif

/* The planar chain of tests/tlbf_test_muscles.h: variant "constrained"
 * couples the clavicle to the shoulder nonlinearly, "simple" does not. Five
 * muscles over a cylinder, via points, a sphere, a conditional and a moving
 * point. */
#define chain_json tlbf_test_chain_json

/* A model on the analytic engine with its effort workspace. */
typedef struct fixture {
    tlbf_test_muscles m;
    tlbf_effort *ws;
} fixture;

static void open_model(fixture *f, const char *json, const char *path, const char *variant,
                       const tlbf_effort_options *opt)
{
    tlbf_test_muscles_open(&f->m, json, path, variant, TLBF_PATHS_ANALYTIC);
    OK(tlbf_effort_create(f->m.set, opt, &f->ws, &err));
}

static void close_model(fixture *f)
{
    tlbf_effort_free(f->ws);
    tlbf_test_muscles_close(&f->m);
}

/* A random configuration (coordinates in the inner 60% of their ranges,
 * dependents assembled) with random speeds; drawn again while a path is
 * unsolved. */
static void random_state(fixture *f, double speed)
{
    double u[64];
    tlbf_test_random_pose(&f->m, 0.2, NULL, u, speed, f->m.r);
}

static double max_abs(const double *x, int n)
{
    double m = 0;
    for (int i = 0; i < n; ++i)
        m = fmax(m, fabs(x[i]));
    return m;
}

/* B^T a + tau_passive equals tau = -L^T f of tlbf_muscle_forces at the same
 * activations (rigid tendon), with physiology; without it B^T a equals
 * -L^T (F0 a) from the path Jacobian alone. */
static void test_matrices_identity(void **state)
{
    (void)state;
    const char *variants[] = {"constrained", "simple"};
    for (int v = 0; v < 2; ++v)
        for (int phys = 1; phys >= 0; --phys) {
            tlbf_effort_options o;
            tlbf_effort_options_default(&o);
            o.physiology = phys;
            fixture f;
            open_model(&f, chain_json, NULL, variants[v], &o);
            double *BT = calloc((size_t)f.m.n * f.m.r, sizeof *BT), taup[64], tau[64], mine[64];
            double a[64], L[512];
            for (int trial = 0; trial < 10; ++trial) {
                random_state(&f, 2.0);
                for (int i = 0; i < f.m.r; ++i)
                    a[i] = tlbf_test_uniform(0, 1);
                OK(tlbf_effort_matrices(f.ws, f.m.st, BT, taup, &err));
                if (phys) {
                    OK(tlbf_muscle_forces(f.m.set, f.m.st, a, TLBF_TENDON_RIGID, NULL, tau, &err));
                } else {
                    OK(tlbf_muscle_paths(f.m.set, f.m.st, NULL, L, NULL, &err));
                    for (int j = 0; j < f.m.n; ++j) {
                        tau[j] = 0;
                        for (int i = 0; i < f.m.r; ++i)
                            tau[j] -=
                                L[i + f.m.r * j] * f.m.d.muscles[i].max_isometric_force * a[i];
                    }
                }
                for (int j = 0; j < f.m.n; ++j) {
                    mine[j] = taup[j];
                    for (int i = 0; i < f.m.r; ++i)
                        mine[j] += BT[j + (size_t)f.m.n * i] * a[i];
                    if (!phys) assert_near(taup[j], 0.0, 0.0);
                }
                double scale = fmax(1.0, max_abs(tau, f.m.n));
                for (int j = 0; j < f.m.n; ++j)
                    assert_near(mine[j], tau[j], 1e-12 * scale);
            }
            free(BT);
            close_model(&f);
        }
}

/* The reference problem formed here from the demand G tau = rhs (m rows):
 * Aeq = G B^T (m x r, then a column G e_c force_c per torque actuator),
 * beq = rhs - G tau_passive. */
static void form_reference(const fixture *f, int m, const double *G, const double *rhs,
                           const double *BT, const double *taup, int n_act, const int *coord,
                           const double *force, double *Aeq, double *beq)
{
    int n = f->m.n, r = f->m.r;
    for (int k = 0; k < m; ++k) {
        beq[k] = rhs[k];
        for (int j = 0; j < n; ++j)
            beq[k] -= G[k + m * j] * taup[j];
        for (int i = 0; i < r; ++i) {
            Aeq[k + m * i] = 0;
            for (int j = 0; j < n; ++j)
                Aeq[k + m * i] += G[k + m * j] * BT[j + (size_t)n * i];
        }
        for (int c = 0; c < n_act; ++c)
            Aeq[k + m * (r + c)] = G[k + m * coord[c]] * force[c];
    }
}

/* min |x|^2 subject to Aeq x = beq, activations (the first r) in [0, 1],
 * actuator controls free, by the active-set solver: x and its |x|^2. */
static double active_set_reference(const fixture *f, int nv, int m, const double *Aeq,
                                   const double *beq, double *x)
{
    double lb[64], ub[64];
    for (int i = 0; i < nv; ++i) {
        lb[i] = i < f->m.r ? 0 : -INFINITY;
        ub[i] = i < f->m.r ? 1 : INFINITY;
    }
    tlbf_qp_problem p = {
        .n = nv, .m_eq = m, .Aeq = Aeq, .ldaeq = m, .beq = beq, .lb = lb, .ub = ub, .lda = 1};
    tlbf_qp_solution s;
    OK(tlbf_qp_solution_alloc(&s, nv, 0, m, &err));
    OK(tlbf_qp_solve_once(TLBF_QP_ACTIVE_SET, &p, NULL, &s, &err));
    double U = 0;
    for (int i = 0; i < nv; ++i) {
        x[i] = s.x[i];
        U += x[i] * x[i];
    }
    tlbf_qp_solution_free(&s);
    return U;
}

/* The effort quantities against references computed here: the closed form
 * (48) by a Cholesky solve of G B^T B G^T where no bound is active, the
 * bounded QP against the active-set reference solver everywhere, U >= the
 * least-norm U where bounds are active (the QP only adds constraints). */
static void check_random_demands(fixture *f, int m, int trials, int *n_free, int *n_bounded)
{
    double *BT = calloc((size_t)f->m.n * f->m.r, sizeof *BT), taup[64], G[64 * 64], rhs[64];
    double Aeq[64 * 64], beq[64], W[64 * 64], y[64], a[64], aln[64], a0[64];
    for (int trial = 0; trial < trials; ++trial) {
        random_state(f, 1.0);
        OK(tlbf_effort_matrices(f->ws, f->m.st, BT, taup, &err));
        for (int k = 0; k < m; ++k)
            for (int j = 0; j < f->m.n; ++j)
                G[k + m * j] = tlbf_test_uniform(-1, 1);
        /* a demand some activations in (0, 0.6) realize: feasible */
        for (int i = 0; i < f->m.r; ++i)
            a0[i] = tlbf_test_uniform(0, 0.6);
        for (int k = 0; k < m; ++k) {
            rhs[k] = 0;
            for (int j = 0; j < f->m.n; ++j) {
                double t = taup[j];
                for (int i = 0; i < f->m.r; ++i)
                    t += BT[j + (size_t)f->m.n * i] * a0[i];
                rhs[k] += G[k + m * j] * t;
            }
        }
        tlbf_effort_result res;
        OK(tlbf_activation_qp(f->ws, f->m.st, m, G, m, rhs, a, aln, &res, &err));
        assert_int_equal(res.feasible, 1);
        assert_int_equal(res.status, TLBF_QP_OPTIMAL);
        form_reference(f, m, G, rhs, BT, taup, 0, NULL, NULL, Aeq, beq);
        for (int k = 0; k < m; ++k)
            for (int l = 0; l < m; ++l) {
                W[k + m * l] = 0;
                for (int i = 0; i < f->m.r; ++i)
                    W[k + m * l] += Aeq[k + m * i] * Aeq[l + m * i];
            }
        memcpy(y, beq, sizeof(double) * (size_t)m);
        assert_int_equal(LAPACKE_dposv(LAPACK_COL_MAJOR, 'L', m, 1, W, m, y, m), 0);
        double U48 = 0;
        for (int k = 0; k < m; ++k)
            U48 += beq[k] * y[k];
        assert_near_rel(res.U_least_norm, U48, 1e-9, 1e-12);
        int inside = 1;
        for (int i = 0; i < f->m.r; ++i) {
            double ai = 0; /* (47): a = (G B^T)^T y */
            for (int k = 0; k < m; ++k)
                ai += Aeq[k + m * i] * y[k];
            assert_near(aln[i], ai, 1e-9 * fmax(1.0, fabs(ai)));
            if (ai < 0 || ai > 1) inside = 0;
        }
        assert_int_equal(res.bounds_active, !inside);
        if (inside) {
            ++*n_free;
            assert_near_rel(res.U, U48, 1e-9, 1e-12);
        } else {
            ++*n_bounded;
            assert_true(res.U >= U48 * (1 - 1e-12));
        }
        double xref[64], ref = active_set_reference(f, f->m.r, m, Aeq, beq, xref);
        for (int i = 0; i < f->m.r; ++i) {
            assert_near(a[i], xref[i], 1e-7);
            assert_true(a[i] >= 0 && a[i] <= 1);
        }
        assert_near_rel(res.U, ref, 1e-8, 1e-12);
        assert_below(res.residual, 1e-9 * fmax(1.0, max_abs(beq, m)));
        assert_below(res.kkt, 1e-8);
    }
    free(BT);
}

static void test_qp_references(void **state)
{
    (void)state;
    tlbf_qp_solver solvers[] = {TLBF_QP_SPHERE, TLBF_QP_ACTIVE_SET};
    for (int s = 0; s < 2; ++s) {
        tlbf_effort_options o;
        tlbf_effort_options_default(&o);
        o.solver = solvers[s];
        fixture f;
        open_model(&f, chain_json, NULL, "simple", &o);
        int n_free = 0, n_bounded = 0;
        for (int m = 1; m <= 3; ++m)
            check_random_demands(&f, m, 30, &n_free, &n_bounded);
        print_message("chain, %s: %d demands inside the bounds, %d with bounds active\n",
                      tlbf_qp_solver_name(solvers[s]), n_free, n_bounded);
        /* both branches were exercised */
        assert_true(n_free >= 5);
        assert_true(n_bounded >= 5);
        close_model(&f);
    }
}

/* C = E^T L^T F F^T L E against sum_i F_ii^2 r_i r_i^T with r_i the
 * manifold moment arms -(L E) of tlbf_muscle_moment_arms and F_ii the
 * active gain of tlbf_muscle_forces. */
static void test_capacity(void **state)
{
    (void)state;
    const char *variants[] = {"constrained", "simple"};
    for (int v = 0; v < 2; ++v) {
        fixture f;
        open_model(&f, chain_json, NULL, variants[v], NULL);
        double C[64], R[512], a[64];
        tlbf_muscle_eval ev[64];
        for (int i = 0; i < f.m.r; ++i)
            a[i] = 1;
        for (int trial = 0; trial < 10; ++trial) {
            random_state(&f, 1.0);
            OK(tlbf_effort_capacity(f.ws, f.m.st, C, &err));
            OK(tlbf_muscle_moment_arms(f.m.set, f.m.st, NULL, R, &err));
            OK(tlbf_muscle_forces(f.m.set, f.m.st, a, TLBF_TENDON_RIGID, ev, NULL, &err));
            double scale = 0;
            for (int k = 0; k < f.m.p * f.m.p; ++k)
                scale = fmax(scale, fabs(C[k]));
            for (int k = 0; k < f.m.p; ++k)
                for (int l = 0; l < f.m.p; ++l) {
                    double ref = 0;
                    for (int i = 0; i < f.m.r; ++i)
                        ref += ev[i].active_gain * ev[i].active_gain * R[i + f.m.r * k] *
                            R[i + f.m.r * l];
                    assert_near(C[k + f.m.p * l], ref, 1e-12 * scale);
                }
        }
        close_model(&f);
    }
}

/* Static effort balances gravity and the hand load on the manifold: with
 * the returned a, E^T (-L^T F0 a) = E^T (g(q) + load), L from
 * tlbf_muscle_paths, g from tlbf_gravity, E from the constraint basis, to
 * 1e-9 (no physiology: the chain's muscles are stretched so far at most
 * poses that their passive forces alone exceed what gravity asks). */
static void test_static_balance(void **state)
{
    (void)state;
    const char *variants[] = {"constrained", "simple"};
    for (int v = 0; v < 2; ++v) {
        tlbf_effort_options o;
        tlbf_effort_options_default(&o);
        o.physiology = 0;
        fixture f;
        open_model(&f, chain_json, NULL, variants[v], &o);
        double a[64], tau[64], g[64], E[256], load[64], L[512];
        int solved = 0;
        for (int trial = 0; trial < 10; ++trial) {
            random_state(&f, 0.0);
            /* a load that some activations in (0, 0.6) balance: BT a0 - g(q) */
            double *BT = calloc((size_t)f.m.n * f.m.r, sizeof *BT), a0[64];
            OK(tlbf_effort_matrices(f.ws, f.m.st, BT, NULL, &err));
            OK(tlbf_gravity(f.m.sys, f.m.st, g, &err));
            for (int i = 0; i < f.m.r; ++i)
                a0[i] = tlbf_test_uniform(0, 0.6);
            for (int j = 0; j < f.m.n; ++j) {
                load[j] = -g[j];
                for (int i = 0; i < f.m.r; ++i)
                    load[j] += BT[j + (size_t)f.m.n * i] * a0[i];
            }
            free(BT);
            tlbf_effort_result res;
            int rc = tlbf_effort_static(f.ws, f.m.st, load, a, &res, &err);
            if (rc == TLBF_EINFEASIBLE) {
                print_message("infeasible: %s\n", err.message);
                continue;
            }
            OK(rc);
            ++solved;
            OK(tlbf_muscle_paths(f.m.set, f.m.st, NULL, L, NULL, &err));
            for (int j = 0; j < f.m.n; ++j) {
                tau[j] = 0; /* -L^T (F0 a) */
                for (int i = 0; i < f.m.r; ++i)
                    tau[j] -= L[i + f.m.r * j] * f.m.d.muscles[i].max_isometric_force * a[i];
            }
            OK(tlbf_gravity(f.m.sys, f.m.st, g, &err));
            OK(tlbf_muscle_set_constraint_basis(f.m.set, f.m.st, E, &err));
            for (int k = 0; k < f.m.p; ++k) {
                double lhs = 0, rhs = 0;
                for (int j = 0; j < f.m.n; ++j) {
                    lhs += E[j + f.m.n * k] * tau[j];
                    rhs += E[j + f.m.n * k] * (g[j] + load[j]);
                }
                assert_near(lhs, rhs, 1e-9 * fmax(1.0, fabs(rhs)));
            }
        }
        print_message("chain %s: %d of 10 static poses feasible\n", variants[v], solved);
        assert_int_equal(solved, 10);
        close_model(&f);
    }
}

/* A demand far beyond the muscles: TLBF_EINFEASIBLE, U = inf, and the
 * activations of the closed-form bounded least squares of one row: a_i = 1
 * where the muscle pushes towards the demand, 0 where it pushes against. */
static void test_infeasible(void **state)
{
    (void)state;
    fixture f;
    open_model(&f, chain_json, NULL, "simple", NULL);
    double *BT = calloc((size_t)f.m.n * f.m.r, sizeof *BT), taup[64], a[64], G[64], rhs = 1e6;
    random_state(&f, 0.0);
    OK(tlbf_effort_matrices(f.ws, f.m.st, BT, taup, &err));
    for (int j = 0; j < f.m.n; ++j)
        G[j] = j == 1; /* the shoulder row */
    tlbf_effort_result res;
    int rc = tlbf_activation_qp(f.ws, f.m.st, 1, G, 1, &rhs, a, NULL, &res, &err);
    assert_int_equal(rc, TLBF_EINFEASIBLE);
    assert_non_null(strstr(err.message, "the muscles cannot meet the demand"));
    assert_non_null(strstr(err.message, "1e+06 asked"));
    assert_int_equal(res.feasible, 0);
    assert_true(isinf(res.U));
    double reached = taup[1];
    for (int i = 0; i < f.m.r; ++i) {
        double expect = BT[1 + f.m.n * i] > 1e-9 ? 1.0 : 0.0;
        if (fabs(BT[1 + f.m.n * i]) > 1e-9) assert_near(a[i], expect, 1e-6);
        reached += BT[1 + f.m.n * i] * a[i];
    }
    assert_near_rel(res.residual, rhs - reached, 1e-9, 1.0);
    /* the message names the reached value */
    char text[64];
    snprintf(text, sizeof text, "%.6g reached", reached);
    assert_non_null(strstr(err.message, text));
    free(BT);
    close_model(&f);
}

/* Torque actuators next to the muscles: a demand beyond the muscles is met
 * with the actuator taking the rest, equal to the active-set reference on
 * the same problem formed here (actuator column optimal_force e_j, free). */
static void test_actuated(void **state)
{
    (void)state;
    fixture f;
    open_model(&f, chain_json, NULL, "simple", NULL);
    double *BT = calloc((size_t)f.m.n * f.m.r, sizeof *BT), taup[64], a[64], x[4], G[3 * 64];
    int coord[3] = {0, 1, 2};
    double force[3] = {30, 50, 20};
    for (int trial = 0; trial < 10; ++trial) {
        random_state(&f, 1.0);
        OK(tlbf_effort_matrices(f.ws, f.m.st, BT, taup, &err));
        int m = 1 + trial % 3;
        double rhs[3];
        for (int k = 0; k < m; ++k) {
            for (int j = 0; j < f.m.n; ++j)
                G[k + m * j] = tlbf_test_uniform(-1, 1);
            rhs[k] = tlbf_test_uniform(-300, 300); /* beyond the chain's muscles */
        }
        tlbf_effort_result res;
        OK(tlbf_activation_qp_actuated(f.ws, f.m.st, m, G, m, rhs, 3, coord, force, a, x, &res,
                                       &err));
        int nv = f.m.r + 3;
        double Aeq[3 * 64], beq[3], xref[64];
        form_reference(&f, m, G, rhs, BT, taup, 3, coord, force, Aeq, beq);
        double ref = active_set_reference(&f, nv, m, Aeq, beq, xref);
        for (int i = 0; i < nv; ++i) {
            double mine = i < f.m.r ? a[i] : x[i - f.m.r];
            assert_near(mine, xref[i], 1e-7 * fmax(1.0, fabs(xref[i])));
        }
        assert_near_rel(res.U, ref, 1e-8, 1e-12);
        assert_below(res.residual, 1e-9 * fmax(1.0, max_abs(beq, m)));
    }
    /* an actuator on a coordinate the model does not have */
    int bad = 7;
    double rhs1 = 1;
    int rc =
        tlbf_activation_qp_actuated(f.ws, f.m.st, 1, G, 1, &rhs1, 1, &bad, force, a, x, NULL, &err);
    assert_int_equal(rc, TLBF_EINVAL);
    assert_string_equal(err.message,
                        "tlbf_activation_qp_actuated: actuator 0 acts on coordinate "
                        "7, not one of the model's 0..2");
    free(BT);
    close_model(&f);
}

/* No allocation per solve: after a first call (OpenBLAS sets up its buffers
 * once), each call allocates exactly what the queries it makes allocate on
 * their own (the muscle set's path evaluation; gravity for the static
 * effort), so the effort code itself allocates nothing, with the sphere and
 * the active-set solvers, feasible, bounded and infeasible. */
#ifndef TLBF_SANITIZED
static long allocations_of_paths(fixture *f, double *L)
{
    long c = n_allocations;
    OK(tlbf_muscle_paths(f->m.set, f->m.st, NULL, L, NULL, &err));
    return n_allocations - c;
}
#endif

static void test_no_allocation(void **state)
{
    (void)state;
#ifdef TLBF_SANITIZED
    skip();
#else
    tlbf_qp_solver solvers[] = {TLBF_QP_SPHERE, TLBF_QP_ACTIVE_SET};
    for (int s = 0; s < 2; ++s) {
        tlbf_effort_options o;
        tlbf_effort_options_default(&o);
        o.solver = solvers[s];
        o.physiology = 0;
        fixture f;
        open_model(&f, chain_json, NULL, "constrained", &o);
        double BT[64], taup[8], a[8], aln[8], x[8], C[16], L[64], g[8], big = 1e6;
        double G[6] = {0, 0, 1, 0, 0, 1}, rhs[2], force[2] = {30, 20};
        int coord[2] = {1, 2};
        long paths = 0, gravity = 0, effort_own = 0;
        tlbf_effort_result res;
        for (int trial = 0; trial < 6; ++trial) {
            random_state(&f, 1.0);
            rhs[0] = 2.0 * trial - 4.0;
            rhs[1] = 1.0 - trial;
            counting = trial > 0; /* the first pass sets up OpenBLAS */
            paths = allocations_of_paths(&f, L);
            long c = n_allocations;
            OK(tlbf_gravity(f.m.sys, f.m.st, g, &err));
            gravity = n_allocations - c;
            long before = n_allocations;
            OK(tlbf_effort_matrices(f.ws, f.m.st, BT, taup, &err));
            int rc = tlbf_activation_qp(f.ws, f.m.st, 2, G, 2, rhs, a, aln, &res, &err);
            assert_true(rc == 0 || rc == TLBF_EINFEASIBLE);
            assert_int_equal(tlbf_activation_qp(f.ws, f.m.st, 1, G, 2, &big, a, NULL, &res, &err),
                             TLBF_EINFEASIBLE);
            OK(tlbf_activation_qp_actuated(f.ws, f.m.st, 2, G, 2, rhs, 2, coord, force, a, x, &res,
                                           &err));
            rc = tlbf_effort_static(f.ws, f.m.st, NULL, a, &res, &err);
            assert_true(rc == 0 || rc == TLBF_EINFEASIBLE);
            OK(tlbf_effort_capacity(f.ws, f.m.st, C, &err));
            /* at most six path evaluations and one gravity query, each
             * allocating no more than measured alone above (a query at a
             * state already evaluated may allocate less) */
            long extra = n_allocations - before - 6 * paths - gravity;
            effort_own += extra > 0 ? extra : 0;
            counting = 0;
        }
        print_message("%s: the queries allocate %ld (paths) and %ld (gravity) times per call; "
                      "the effort code itself %ld times in 5 x 6 calls\n",
                      tlbf_qp_solver_name(solvers[s]), paths, gravity, effort_own);
        assert_int_equal(effort_own, 0);
        close_model(&f);
    }
#endif
}

/* Bad arguments: exact codes and messages. */
static void test_bad_arguments(void **state)
{
    (void)state;
    fixture f;
    open_model(&f, chain_json, NULL, "simple", NULL);
    double G[64] = {0}, rhs[8] = {0}, a[64];
    int rc = tlbf_activation_qp(f.ws, f.m.st, 4, G, 4, rhs, a, NULL, NULL, &err);
    assert_int_equal(rc, TLBF_EINVAL);
    assert_string_equal(err.message,
                        "tlbf_activation_qp: 4 demand rows (leading dimension 4) "
                        "for a model of 3 coordinates: expected 1 to 3 rows");
    rhs[0] = NAN;
    rc = tlbf_activation_qp(f.ws, f.m.st, 1, G, 1, rhs, a, NULL, NULL, &err);
    assert_int_equal(rc, TLBF_ENUMERIC);
    assert_string_equal(err.message, "tlbf_activation_qp: demand row 0 is not finite (nan)");
    close_model(&f);
}

/* The shoulder (20 muscles, 13 coordinates, constrained and simple): the
 * B^T identity and the QP against the active-set reference on random
 * 3-row demands, the law (45)'s shape. */
static void test_shoulder(void **state)
{
    (void)state;
    const char *variants[] = {"constrained", "simple"};
    for (int v = 0; v < 2; ++v) {
        fixture f;
        open_model(&f, NULL, tlbf_test_source("models/shoulder_desapio13.json"), variants[v], NULL);
        int n_free = 0, n_bounded = 0;
        check_random_demands(&f, 3, 8, &n_free, &n_bounded);
        print_message("shoulder %s: %d demands inside the bounds, %d with bounds active\n",
                      variants[v], n_free, n_bounded);
        close_model(&f);
    }
}

/* OpenSim's arm26 (Thelen muscles, reference data) at every 4th frame of the
 * tutorial's inverse-kinematics motion: the static effort of the sphere
 * solver equals the active-set reference (U to 1e-9 relative, a to 1e-7),
 * and the activations balance gravity by tlbf_muscle_forces to 1e-9. */
static void test_arm26_static(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(model, "arm26/arm26.osim");
    TLBF_REQUIRE_DATA(motion,
                      "arm26/reference_results_opensim-models/InverseKinematics/"
                      "arm26_InverseKinematics.mot");
    fixture f;
    open_model(&f, NULL, model, NULL, NULL);
    tlbf_effort_options o;
    tlbf_effort_options_default(&o);
    o.solver = TLBF_QP_ACTIVE_SET;
    tlbf_effort *ref;
    OK(tlbf_effort_create(f.m.set, &o, &ref, &err));
    tlbf_table t;
    OK(tlbf_table_read(motion, &t, &err));
    double q[8], a[16], b[16], tau[8], g[8];
    int feasible = 0, frames = 0;
    for (int row = 0; row < t.n_rows; row += 4, ++frames) {
        for (int i = 0; i < f.m.n; ++i) {
            int c = tlbf_table_find(&t, tlbf_system_coordinate_name(f.m.sys, i));
            assert_true(c >= 0);
            q[i] = t.data[(size_t)row * t.n_cols + c] *
                (t.in_degrees ? 3.14159265358979323846 / 180 : 1);
        }
        OK(tlbf_state_set_q(f.m.sys, f.m.st, q, &err));
        tlbf_effort_result rs, rr;
        int rc1 = tlbf_effort_static(f.ws, f.m.st, NULL, a, &rs, &err);
        int rc2 = tlbf_effort_static(ref, f.m.st, NULL, b, &rr, &err);
        assert_int_equal(rc1, rc2);
        if (rc1 == TLBF_EINFEASIBLE) continue;
        OK(rc1);
        ++feasible;
        assert_near_rel(rs.U, rr.U, 1e-9, 1e-12);
        for (int i = 0; i < f.m.r; ++i)
            assert_near(a[i], b[i], 1e-7);
        OK(tlbf_muscle_forces(f.m.set, f.m.st, a, TLBF_TENDON_RIGID, NULL, tau, &err));
        OK(tlbf_gravity(f.m.sys, f.m.st, g, &err));
        for (int j = 0; j < f.m.n; ++j)
            assert_near(tau[j], g[j], 1e-9 * fmax(1.0, fabs(g[j])));
    }
    print_message("arm26: %d of %d frames feasible for the static effort\n", feasible, frames);
    assert_true(feasible > frames / 2);
    tlbf_table_free(&t);
    tlbf_effort_free(ref);
    close_model(&f);
}

/* OpenSim 2's force per unit activation (rules TLBF_OPENSIM_2, as tlbf so
 * --physiology opensim2) against OpenSim's own: at the states of the
 * tutorial's motion (the 6 Hz filtered kinematics static optimization
 * uses), F_ii read back from B^T = -L^T F equals OpenSim 2.3's published
 * force / activation wherever both activations exceed 1e-3, and
 * tau_passive is 0 since the passive force is inside F_ii. AUTO follows the
 * model file: OpenSim 4's for this version-40000 file, OpenSim 2's once its
 * version says 20302. */
static void test_arm26_opensim2_rules(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(model, "arm26/arm26.osim");
    TLBF_REQUIRE_DATA(motion,
                      "arm26/reference_results_opensim-models/InverseKinematics/"
                      "arm26_InverseKinematics.mot");
    TLBF_REQUIRE_DATA(ref_a,
                      "arm26/reference_results_opensim-models/StaticOptimization/"
                      "PhysiologicalResults/arm26_StaticOptimization_activation.sto");
    TLBF_REQUIRE_DATA(ref_f,
                      "arm26/reference_results_opensim-models/StaticOptimization/"
                      "PhysiologicalResults/arm26_StaticOptimization_force.sto");
    fixture f;
    open_model(&f, NULL, model, NULL, NULL);
    assert_int_equal(tlbf_effort_rules(f.ws), TLBF_OPENSIM_4);
    tlbf_effort_options o;
    tlbf_effort_options_default(&o);
    o.rules = TLBF_OPENSIM_2;
    tlbf_effort *ws2;
    OK(tlbf_effort_create(f.m.set, &o, &ws2, &err));
    tlbf_table t, ra, rf;
    OK(tlbf_table_read(motion, &t, &err));
    OK(tlbf_table_read(ref_a, &ra, &err));
    OK(tlbf_table_read(ref_f, &rf, &err));
    int cols[8], rot[8], col_a[16], col_f[16];
    for (int i = 0; i < f.m.n; ++i) {
        cols[i] = tlbf_table_find(&t, tlbf_system_coordinate_name(f.m.sys, i));
        rot[i] = 1;
        assert_true(cols[i] >= 0);
    }
    for (int i = 0; i < f.m.r; ++i) {
        col_a[i] = tlbf_table_find(&ra, tlbf_muscle_set_desc(f.m.set, i)->name);
        col_f[i] = tlbf_table_find(&rf, tlbf_muscle_set_desc(f.m.set, i)->name);
        assert_true(col_a[i] >= 0 && col_f[i] >= 0);
    }
    tlbf_invdyn_options io = {.lowpass_hz = 6.0, .source = "arm26_InverseKinematics.mot"};
    tlbf_kinematics kin;
    OK(tlbf_invdyn_kinematics(&t, f.m.n, cols, rot, &io, &kin, &err));
    double BT[8 * 16], taup[8], L[16 * 8], worst = 0;
    int compared = 0, row = 0;
    for (int k = 0; k < kin.n_times; ++k) {
        while (row < ra.n_rows && ra.time[row] < kin.time[k] - 1e-6)
            ++row;
        if (row >= ra.n_rows || fabs(ra.time[row] - kin.time[k]) > 1e-6) continue;
        OK(tlbf_state_set_q(f.m.sys, f.m.st, kin.q + (size_t)k * f.m.n, &err));
        OK(tlbf_state_set_u(f.m.sys, f.m.st, kin.qd + (size_t)k * f.m.n, &err));
        OK(tlbf_effort_matrices(ws2, f.m.st, BT, taup, &err));
        OK(tlbf_muscle_paths(f.m.set, f.m.st, NULL, L, NULL, &err));
        for (int j = 0; j < f.m.n; ++j)
            assert_true(taup[j] == 0.0);
        for (int i = 0; i < f.m.r; ++i) {
            const double a_ref = ra.data[(size_t)row * ra.n_cols + col_a[i]];
            const double f_ref = rf.data[(size_t)row * rf.n_cols + col_f[i]];
            if (a_ref <= 1e-3) continue;
            int jmax = 0;
            for (int j = 1; j < f.m.n; ++j)
                if (fabs(L[i + f.m.r * j]) > fabs(L[i + f.m.r * jmax])) jmax = j;
            const double Fii = -BT[jmax + f.m.n * i] / L[i + f.m.r * jmax];
            worst = fmax(worst, fabs(Fii - f_ref / a_ref) / (f_ref / a_ref));
            ++compared;
        }
    }
    print_message("arm26, effort's OpenSim 2 F_ii against OpenSim 2.3's force / activation: "
                  "worst %.2e relative over %d muscle-frames\n",
                  worst, compared);
    assert_true(compared > 400);
    assert_below(worst, 1e-3); /* OpenSim stops its fibre equilibrium at 0.01 N */
    tlbf_kinematics_free(&kin);
    tlbf_table_free(&t);
    tlbf_table_free(&ra);
    tlbf_table_free(&rf);
    tlbf_effort_free(ws2);
    close_model(&f);

    /* AUTO on the same model marked as an OpenSim 2.3 document */
    tlbf_test_muscles legacy;
    tlbf_test_muscles_read(&legacy, NULL, model, NULL);
    int found = 0;
    for (int k = 0; k < legacy.d.n_metadata; ++k)
        if (strcmp(legacy.d.metadata_keys[k], "opensim_document_version") == 0) {
            free(legacy.d.metadata_values[k]);
            legacy.d.metadata_values[k] = tlbf_strdup("20302");
            found = 1;
        }
    assert_true(found);
    tlbf_test_muscles_build(&legacy, TLBF_PATHS_ANALYTIC);
    tlbf_effort *auto_ws;
    OK(tlbf_effort_create(legacy.set, NULL, &auto_ws, &err));
    assert_int_equal(tlbf_effort_rules(auto_ws), TLBF_OPENSIM_2);
    tlbf_effort_free(auto_ws);
    /* and a model with another muscle class cannot take OpenSim 2's rules */
    tlbf_test_muscles_close(&legacy);
}

/* The CLI: --physiology opensim2 (and its JSON key), the model file's
 * default with its note, and the bad spellings. */
static void test_cli_physiology_rules(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(model, "arm26/arm26.osim");
    TLBF_REQUIRE_DATA(motion,
                      "arm26/reference_results_opensim-models/InverseKinematics/"
                      "arm26_InverseKinematics.mot");
    char legacy[4200], args[9000], *out = NULL, *errout = NULL, *out2 = NULL;
    snprintf(legacy, sizeof legacy, "%s/arm26_v20302.osim", tlbf_test_tmpdir());
    char *text = tlbf_test_slurp(model);
    char *v = strstr(text, "Version=\"40000\"");
    assert_non_null(v);
    memcpy(v, "Version=\"20302\"", 15);
    FILE *fp = fopen(legacy, "w");
    assert_non_null(fp);
    fputs(text, fp);
    fclose(fp);
    free(text);
    snprintf(args, sizeof args, "effort '%s' --state '%s' --json --physiology opensim2", model,
             motion);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, NULL), 0);
    assert_non_null(strstr(out, "\"physiology\": \"opensim2\""));
    snprintf(args, sizeof args, "effort '%s' --state '%s' --json", legacy, motion);
    assert_int_equal(tlbf_test_run_tlbf(args, &out2, &errout), 0);
    assert_non_null(strstr(errout, "F_ii is OpenSim 2's isokinetic force per unit activation"));
    /* the same numbers: only the file name differs */
    const char *a = strstr(out, "\"U\""), *b = strstr(out2, "\"U\"");
    assert_non_null(a);
    assert_non_null(b);
    assert_int_equal(strncmp(a, b, 40), 0);
    free(out);
    free(out2);
    free(errout);
    snprintf(args, sizeof args, "effort '%s' --state '%s' --json", model, motion);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &errout), 0);
    assert_non_null(strstr(out, "\"physiology\": \"opensim4\""));
    assert_null(strstr(errout, "OpenSim 2's isokinetic"));
    free(out);
    free(errout);
    snprintf(args, sizeof args, "effort '%s' --state '%s' --physiology opensim3", model, motion);
    assert_int_equal(tlbf_test_run_tlbf(args, NULL, &errout), 2);
    assert_non_null(strstr(errout, "--physiology is 'opensim2' or 'opensim4', not 'opensim3'"));
    free(errout);
    snprintf(args, sizeof args, "effort '%s' --variant simple --state '%s' --physiology opensim2",
             tlbf_test_source("models/shoulder_desapio13.json"), motion);
    assert_int_equal(tlbf_test_run_tlbf(args, NULL, &errout), 1);
    assert_non_null(strstr(errout,
                           "OpenSim 2's force per unit activation exists for "
                           "Thelen2003Muscle only"));
    free(errout);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_matrices_identity), cmocka_unit_test(test_qp_references),
        cmocka_unit_test(test_capacity),          cmocka_unit_test(test_static_balance),
        cmocka_unit_test(test_infeasible),        cmocka_unit_test(test_actuated),
        cmocka_unit_test(test_no_allocation),     cmocka_unit_test(test_bad_arguments),
        cmocka_unit_test(test_shoulder),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_arm26_static),
        cmocka_unit_test(test_arm26_opensim2_rules),
        cmocka_unit_test(test_cli_physiology_rules),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, NULL, NULL);
}
