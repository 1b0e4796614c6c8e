/* test_qp.c - the QP layer: closed-form solutions, KKT certificates and
 * multipliers on random instances for every solver (against the reference
 * solver and finite differences of the optimal value), infeasibility,
 * degenerate columns, warm starts, the literal variant and the reserve
 * fallback. */
#include "tlbf_test_util.h"
#include "qp_random.h"
#include "tlbf_qpbench.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const tlbf_qp_solver ALL[4] = {TLBF_QP_SPHERE, TLBF_QP_SPHERE_LITERAL, TLBF_QP_ACTIVE_SET,
                                      TLBF_QP_IPOPT};
/* exact solvers: sphere (polished) and the reference */
static const tlbf_qp_solver EXACT[2] = {TLBF_QP_SPHERE, TLBF_QP_ACTIVE_SET};

static double tol_of(tlbf_qp_solver s)
{
    return s == TLBF_QP_IPOPT ? 1e-6 : 1e-9;
}

/* deterministic uniform numbers for the tests (independent of the generator) */
static unsigned long long rng_state = 88172645463325252ULL;
static double urand(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) / 9007199254740992.0;
}

static int solve(tlbf_qp_solver solver, const tlbf_qp_problem *p, const tlbf_qp_options *o,
                 tlbf_qp_solution *s)
{
    tlbf_error err = {0};
    int rc = tlbf_qp_solution_alloc(s, p->n, p->m_ineq, p->m_eq, &err);
    assert_int_equal(rc, 0);
    return tlbf_qp_solve_once(solver, p, o, s, &err);
}

/* -------------------------------------------------------- closed forms */

static void test_unconstrained_inside_box(void **state)
{
    (void)state;
    /* H diagonal, x* = -H^{-1} f inside the box: the answer is x*, all l = 0 */
    double H[9] = {2, 0, 0, 0, 4, 0, 0, 0, 8}, xs[3] = {0.3, -0.2, 0.5}, f[3], lb[3], ub[3];
    for (int j = 0; j < 3; ++j) {
        f[j] = -H[j * 4] * xs[j];
        lb[j] = -1;
        ub[j] = 1;
    }
    tlbf_qp_problem p = {
        .n = 3, .H = H, .ldh = 3, .f = f, .lb = lb, .ub = ub, .lda = 1, .ldaeq = 1};
    for (int k = 0; k < 4; ++k) {
        tlbf_qp_solution s;
        assert_int_equal(solve(ALL[k], &p, NULL, &s), 0);
        for (int j = 0; j < 3; ++j) {
            assert_true(fabs(s.x[j] - xs[j]) < 1e2 * tol_of(ALL[k]));
            assert_true(fabs(s.lambda_lower[j]) < 1e2 * tol_of(ALL[k]));
            assert_true(fabs(s.lambda_upper[j]) < 1e2 * tol_of(ALL[k]));
        }
        assert_true(tlbf_qp_kkt_max(&s.kkt) < tol_of(ALL[k]));
        tlbf_qp_solution_free(&s);
    }
}

static void test_every_bound_active(void **state)
{
    (void)state;
    /* H = I, f = -(5, 6, 7, ...) pushes every x_j to ub_j; l_up = -(ub + f) */
    enum { N = 6 };
    double f[N], lb[N], ub[N];
    for (int j = 0; j < N; ++j) {
        f[j] = j % 2 ? -(5.0 + j) : 4.0 + j; /* odd: to ub, even: to lb */
        lb[j] = -0.5 - 0.1 * j;
        ub[j] = 0.25 + 0.1 * j;
    }
    tlbf_qp_problem p = {.n = N, .f = f, .lb = lb, .ub = ub, .lda = 1, .ldaeq = 1, .ldh = N};
    for (int k = 0; k < 4; ++k) {
        if (ALL[k] == TLBF_QP_SPHERE_LITERAL)
            continue; /* no polish: it ends near the vertex, not on it (test_literal_variant) */
        tlbf_qp_solution s;
        assert_int_equal(solve(ALL[k], &p, NULL, &s), 0);
        double t = 1e2 * tol_of(ALL[k]);
        for (int j = 0; j < N; ++j) {
            if (j % 2) {
                assert_true(fabs(s.x[j] - ub[j]) < t);
                assert_true(fabs(s.lambda_upper[j] - (-(ub[j] + f[j]))) < t * 10);
                assert_true(fabs(s.lambda_lower[j]) < t);
            } else {
                assert_true(fabs(s.x[j] - lb[j]) < t);
                assert_true(fabs(s.lambda_lower[j] - (lb[j] + f[j])) < t * 10);
                assert_true(fabs(s.lambda_upper[j]) < t);
            }
        }
        tlbf_qp_solution_free(&s);
    }
}

static void test_single_equality_closed_form(void **state)
{
    (void)state;
    /* min 1/2 ||x||^2 s.t. a^T x = c: x = a c / ||a||^2, l_eq = -c / ||a||^2 */
    enum { N = 5 };
    double a[N] = {1.0, -2.0, 0.5, 3.0, 0.0}, c = 0.7, lb[N], ub[N];
    double aa = 0.0;
    for (int j = 0; j < N; ++j) {
        aa += a[j] * a[j];
        lb[j] = -10;
        ub[j] = 10;
    }
    tlbf_qp_problem p = {
        .n = N, .m_eq = 1, .Aeq = a, .ldaeq = 1, .beq = &c, .lb = lb, .ub = ub, .lda = 1, .ldh = N};
    for (int k = 0; k < 4; ++k) {
        tlbf_qp_solution s;
        int rc = solve(ALL[k], &p, NULL, &s);
        if (ALL[k] == TLBF_QP_SPHERE_LITERAL) {
            /* the slab |a^T x - c| <= eps ||a|| holds; x is within eps of the answer,
             * so the certificate (primal residual) refuses "optimal" */
            assert_true(rc == TLBF_ETOLERANCE || rc == TLBF_EMAXITER);
            if (rc == TLBF_ETOLERANCE) {
                assert_int_equal(s.status, TLBF_QP_INACCURATE);
                assert_true(tlbf_qp_kkt_max(&s.kkt) > TLBF_QP_DEFAULT_KKT_TOL);
            }
            for (int j = 0; j < N; ++j)
                assert_true(fabs(s.x[j] - a[j] * c / aa) < 2e-3);
            tlbf_qp_solution_free(&s);
            continue;
        }
        assert_int_equal(rc, 0);
        double t = 1e2 * tol_of(ALL[k]);
        for (int j = 0; j < N; ++j)
            assert_true(fabs(s.x[j] - a[j] * c / aa) < t);
        assert_true(fabs(s.lambda_eq[0] + c / aa) < t * 10);
        tlbf_qp_solution_free(&s);
    }
}

static void test_quadprog_example(void **state)
{
    (void)state;
    /* MATLAB's quadprog documentation example (linear inequalities): x = (2/3, 4/3),
     * objective -8.2222, lambda.ineqlin = (3.1111, 0.4444, 0) */
    const char *path = tlbf_test_source("tests/data/qp/simple.json");
    tlbf_qp_owned o;
    tlbf_error err = {0};
    assert_int_equal(tlbf_qp_read_json(path, &o, &err), 0);
    for (int k = 0; k < 4; ++k) {
        tlbf_qp_solution s;
        assert_int_equal(solve(ALL[k], &o.p, NULL, &s), 0);
        double t = 1e3 * tol_of(ALL[k]);
        assert_true(fabs(s.x[0] - 2.0 / 3.0) < t);
        assert_true(fabs(s.x[1] - 4.0 / 3.0) < t);
        assert_true(fabs(s.objective + 74.0 / 9.0) < t);
        assert_true(fabs(s.lambda_ineq[0] - 28.0 / 9.0) < t);
        assert_true(fabs(s.lambda_ineq[1] - 4.0 / 9.0) < t);
        assert_true(fabs(s.lambda_ineq[2]) < t);
        tlbf_qp_solution_free(&s);
    }
    tlbf_qp_owned_free(&o);
}

/* -------------------------------------------------------- random instances */

/* a random strictly convex QP with every constraint type and a known feasible point */
typedef struct rq {
    int n, mi, me;
    double H[64], f[8], A[32], b[4], Aeq[16], beq[2], lb[8], ub[8];
    tlbf_qp_problem p;
} rq;

static void random_qp(rq *q)
{
    q->n = 8;
    q->mi = 4;
    q->me = 2;
    const int n = 8;
    double M[64], x0[8];
    for (int i = 0; i < 64; ++i)
        M[i] = urand() - 0.5;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            double s = (i == j) ? 0.5 : 0.0;
            for (int k = 0; k < n; ++k)
                s += M[i + k * n] * M[j + k * n];
            q->H[i + j * n] = s;
        }
    for (int j = 0; j < n; ++j) {
        q->f[j] = 3.0 * (urand() - 0.5);
        x0[j] = 0.8 * (urand() - 0.5);
        q->lb[j] = -0.5;
        q->ub[j] = 0.5;
    }
    for (int i = 0; i < q->mi; ++i) {
        double s = 0.0;
        for (int j = 0; j < n; ++j) {
            q->A[i + j * q->mi] = urand() - 0.5;
            s += q->A[i + j * q->mi] * x0[j];
        }
        q->b[i] = s + 0.05 * urand();
    }
    for (int i = 0; i < q->me; ++i) {
        double s = 0.0;
        for (int j = 0; j < n; ++j) {
            q->Aeq[i + j * q->me] = urand() - 0.5;
            s += q->Aeq[i + j * q->me] * x0[j];
        }
        q->beq[i] = s;
    }
    tlbf_qp_problem p = {.n = n,
                         .m_ineq = q->mi,
                         .m_eq = q->me,
                         .H = q->H,
                         .ldh = n,
                         .f = q->f,
                         .A = q->A,
                         .lda = q->mi,
                         .b = q->b,
                         .Aeq = q->Aeq,
                         .ldaeq = q->me,
                         .beq = q->beq,
                         .lb = q->lb,
                         .ub = q->ub};
    q->p = p;
}

static void test_random_general_all_solvers(void **state)
{
    (void)state;
    for (int inst = 0; inst < 25; ++inst) {
        rq q;
        random_qp(&q);
        tlbf_qp_solution ref;
        assert_int_equal(solve(TLBF_QP_ACTIVE_SET, &q.p, NULL, &ref), 0);
        assert_true(tlbf_qp_kkt_max(&ref.kkt) < 1e-9);
        for (int k = 0; k < 4; ++k) {
            if (ALL[k] == TLBF_QP_SPHERE_LITERAL || ALL[k] == TLBF_QP_ACTIVE_SET) continue;
            tlbf_qp_solution s;
            assert_int_equal(solve(ALL[k], &q.p, NULL, &s), 0);
            double t = tol_of(ALL[k]);
            assert_true(tlbf_qp_kkt_max(&s.kkt) < t);
            assert_true(fabs(s.objective - ref.objective) < t * fmax(1.0, fabs(ref.objective)));
            /* multipliers are unique here (generic instance): compare to the reference */
            double sc = 1e3 * t;
            for (int i = 0; i < q.mi; ++i)
                assert_true(fabs(s.lambda_ineq[i] - ref.lambda_ineq[i]) < sc);
            for (int i = 0; i < q.me; ++i)
                assert_true(fabs(s.lambda_eq[i] - ref.lambda_eq[i]) < sc);
            for (int j = 0; j < q.n; ++j) {
                assert_true(fabs(s.lambda_lower[j] - ref.lambda_lower[j]) < sc);
                assert_true(fabs(s.lambda_upper[j] - ref.lambda_upper[j]) < sc);
            }
            tlbf_qp_solution_free(&s);
        }
        tlbf_qp_solution_free(&ref);
    }
}

static void test_multipliers_are_sensitivities(void **state)
{
    (void)state;
    /* quadprog's convention: d z* / d beq_k = -lambda_eq_k, d z* / d b_i = -lambda_ineq_i
     * (central differences of the optimal value, an independent reference) */
    rq q;
    random_qp(&q);
    for (int k = 0; k < 2; ++k) {
        tlbf_qp_solution s;
        assert_int_equal(solve(EXACT[k], &q.p, NULL, &s), 0);
        const double h = 1e-6;
        for (int i = 0; i < q.me; ++i) {
            double save = q.beq[i], zp, zm;
            tlbf_qp_solution t;
            q.beq[i] = save + h;
            assert_int_equal(solve(EXACT[k], &q.p, NULL, &t), 0);
            zp = t.objective;
            tlbf_qp_solution_free(&t);
            q.beq[i] = save - h;
            assert_int_equal(solve(EXACT[k], &q.p, NULL, &t), 0);
            zm = t.objective;
            tlbf_qp_solution_free(&t);
            q.beq[i] = save;
            assert_true(fabs((zp - zm) / (2 * h) + s.lambda_eq[i]) < 1e-6);
        }
        for (int i = 0; i < q.mi; ++i) {
            double save = q.b[i], zp, zm;
            tlbf_qp_solution t;
            q.b[i] = save + h;
            assert_int_equal(solve(EXACT[k], &q.p, NULL, &t), 0);
            zp = t.objective;
            tlbf_qp_solution_free(&t);
            q.b[i] = save - h;
            assert_int_equal(solve(EXACT[k], &q.p, NULL, &t), 0);
            zm = t.objective;
            tlbf_qp_solution_free(&t);
            q.b[i] = save;
            assert_true(fabs((zp - zm) / (2 * h) + s.lambda_ineq[i]) < 1e-6);
        }
        tlbf_qp_solution_free(&s);
    }
}

static void test_random_effort_qps(void **state)
{
    (void)state;
    /* generated static-optimization QPs: exact solvers agree to 1e-9 and pass KKT;
     * Ipopt to its tolerance */
    const int sizes[3][2] = {{6, 2}, {20, 3}, {30, 7}};
    for (int z = 0; z < 3; ++z)
        for (int i = 0; i < 16; ++i) {
            tlbf_qp_family fam = (tlbf_qp_family)(i % 4); /* all feasible families */
            tlbf_qp_effort e;
            tlbf_error err = {0};
            assert_int_equal(
                tlbf_qp_effort_generate(&e, sizes[z][0], sizes[z][1], fam, 100 + i, &err), 0);
            tlbf_qp_solution ref, s;
            assert_int_equal(solve(TLBF_QP_ACTIVE_SET, &e.p, NULL, &ref), 0);
            assert_true(tlbf_qp_kkt_max(&ref.kkt) < 1e-9);
            assert_int_equal(solve(TLBF_QP_SPHERE, &e.p, NULL, &s), 0);
            assert_true(tlbf_qp_kkt_max(&s.kkt) < 1e-9);
            assert_true(fabs(s.objective - ref.objective) <= 1e-9 * fabs(ref.objective));
            tlbf_qp_solution_free(&s);
            if (i < 3) {
                assert_int_equal(solve(TLBF_QP_IPOPT, &e.p, NULL, &s), 0);
                assert_true(tlbf_qp_kkt_max(&s.kkt) < 1e-5);
                assert_true(fabs(s.objective - ref.objective) <= 1e-5 * fabs(ref.objective));
                tlbf_qp_solution_free(&s);
            }
            tlbf_qp_solution_free(&ref);
            tlbf_qp_effort_free(&e);
        }
}

/* -------------------------------------------------------- infeasible and degenerate */

static void test_infeasible_detected(void **state)
{
    (void)state;
    for (int i = 0; i < 6; ++i) {
        tlbf_qp_effort e;
        tlbf_error err = {0};
        assert_int_equal(
            tlbf_qp_effort_generate(&e, 12 + 4 * i, 1 + i % 3, TLBF_QPF_INFEASIBLE, 500 + i, &err),
            0);
        assert_int_equal(e.expected_feasible, 0);
        for (int k = 0; k < 4; ++k) {
            tlbf_qp_solution s;
            int rc = solve(ALL[k], &e.p, NULL, &s);
            assert_int_equal(rc, TLBF_EINFEASIBLE);
            assert_int_equal(s.status, TLBF_QP_INFEASIBLE);
            tlbf_qp_solution_free(&s);
        }
        tlbf_qp_effort_free(&e);
    }
    /* many muscles, few equalities: the sphere's Phase-I stops just short of
     * feasibility there and its polish fails; it used to call these a
     * numerical failure (qpbench 100 x 1 and 100 x 3 instances 18, 19) */
    const int wide[][2] = {{100, 1}, {100, 3}};
    for (int z = 0; z < 2; ++z)
        for (int i = 18; i < 20; ++i) {
            const int r = wide[z][0], k = wide[z][1];
            unsigned long seed = 1000003UL + (unsigned long)r * 7919UL +
                                 (unsigned long)k * 104729UL + (unsigned long)i * 15485863UL;
            tlbf_qp_effort e;
            tlbf_error err = {0};
            assert_int_equal(tlbf_qp_effort_generate(&e, r, k, TLBF_QPF_INFEASIBLE, seed, &err), 0);
            tlbf_qp_solution s;
            int rc = solve(TLBF_QP_SPHERE, &e.p, NULL, &s);
            if (rc != TLBF_EINFEASIBLE) print_message("%d x %d #%d: sphere %d\n", r, k, i, rc);
            assert_int_equal(rc, TLBF_EINFEASIBLE);
            assert_int_equal(s.status, TLBF_QP_INFEASIBLE);
            tlbf_qp_solution_free(&s);
            tlbf_qp_effort_free(&e);
        }
    /* a hand-made one: two muscles give at most 3, 5 asked */
    double Aeq[2] = {1, 2}, beq = 5, lb[2] = {0, 0}, ub[2] = {1, 1};
    tlbf_qp_problem p = {.n = 2,
                         .m_eq = 1,
                         .Aeq = Aeq,
                         .ldaeq = 1,
                         .beq = &beq,
                         .lb = lb,
                         .ub = ub,
                         .lda = 1,
                         .ldh = 2};
    /* each solver says why, where it found out (the sphere used to drop its
     * cause) */
    const char *why[4] = {"Phase-I: the largest ball inside the constraints has radius",
                          "Phase-I: the largest ball inside the constraints has radius",
                          "cannot be met together with the constraints held",
                          "Ipopt: the problem is locally infeasible (status 2)"};
    for (int k = 0; k < 4; ++k) {
        tlbf_qp_solution s;
        tlbf_error err = {0};
        assert_int_equal(tlbf_qp_solution_alloc(&s, 2, 0, 1, &err), 0);
        assert_int_equal(tlbf_qp_solve_once(ALL[k], &p, NULL, &s, &err), TLBF_EINFEASIBLE);
        char head[128];
        snprintf(head, sizeof head,
                 "qp (%s): the constraints admit no point (infeasible problem): ",
                 tlbf_qp_solver_name(ALL[k]));
        assert_memory_equal(err.message, head, strlen(head));
        if (!strstr(err.message, why[k])) print_message("%s\n", err.message);
        assert_non_null(strstr(err.message, why[k]));
        tlbf_qp_solution_free(&s);
    }
}

static void test_degenerate_columns(void **state)
{
    (void)state;
    /* B^T with duplicate columns (0 and 1 equal, 2 and 5 equal) and a zero column
     * (3): the strictly convex optimum gives duplicates equal activations and the
     * zero column none */
    enum { R = 7, K = 2 };
    double Bt[K * R] = {1.0, 0.2, 1.0, 0.2, -0.5, 0.8, 0.0, 0.0, 0.3, -0.7, -0.5, 0.8, 0.6, 0.6};
    double tau[K] = {0.9, 0.4}, lb[R], ub[R];
    for (int j = 0; j < R; ++j) {
        lb[j] = 0;
        ub[j] = 1;
    }
    tlbf_qp_problem p = {.n = R,
                         .m_eq = K,
                         .Aeq = Bt,
                         .ldaeq = K,
                         .beq = tau,
                         .lb = lb,
                         .ub = ub,
                         .lda = 1,
                         .ldh = R};
    tlbf_qp_solution ref;
    assert_int_equal(solve(TLBF_QP_ACTIVE_SET, &p, NULL, &ref), 0);
    for (int k = 0; k < 4; ++k) {
        if (ALL[k] == TLBF_QP_SPHERE_LITERAL) continue;
        tlbf_qp_solution s;
        assert_int_equal(solve(ALL[k], &p, NULL, &s), 0);
        double t = 1e2 * tol_of(ALL[k]);
        assert_true(fabs(s.x[0] - s.x[1]) < t);
        assert_true(fabs(s.x[2] - s.x[5]) < t);
        assert_true(fabs(s.x[3]) < t);
        assert_true(fabs(s.objective - ref.objective) < t);
        assert_true(tlbf_qp_kkt_max(&s.kkt) < tol_of(ALL[k]));
        tlbf_qp_solution_free(&s);
    }
    tlbf_qp_solution_free(&ref);
    /* the generator's degenerate family, larger */
    for (int i = 0; i < 8; ++i) {
        tlbf_qp_effort e;
        tlbf_error err = {0};
        assert_int_equal(tlbf_qp_effort_generate(&e, 40, 5, TLBF_QPF_DEGENERATE, 900 + i, &err), 0);
        tlbf_qp_solution a, b;
        assert_int_equal(solve(TLBF_QP_ACTIVE_SET, &e.p, NULL, &a), 0);
        assert_int_equal(solve(TLBF_QP_SPHERE, &e.p, NULL, &b), 0);
        assert_true(fabs(a.objective - b.objective) <= 1e-9 * fabs(a.objective));
        assert_true(tlbf_qp_kkt_max(&b.kkt) < 1e-9);
        tlbf_qp_solution_free(&a);
        tlbf_qp_solution_free(&b);
        tlbf_qp_effort_free(&e);
    }
}

/* -------------------------------------------------------- warm starts */

static void test_warm_start_same_answer(void **state)
{
    (void)state;
    /* a sequence of QPs along a "motion" (tau drifting): warm from the previous
     * solution (x and working set) gives the cold answer */
    tlbf_qp_effort e;
    tlbf_error err = {0};
    assert_int_equal(tlbf_qp_effort_generate(&e, 30, 4, TLBF_QPF_ACTIVE, 4242, &err), 0);
    double *tau0 = malloc(sizeof(double) * 4);
    memcpy(tau0, e.p.beq, sizeof(double) * 4);
    for (int k = 0; k < 3; ++k) {
        tlbf_qp_solver sv = k == 0 ? TLBF_QP_SPHERE : k == 1 ? TLBF_QP_ACTIVE_SET : TLBF_QP_IPOPT;
        tlbf_qp_solution cold, warm, prev;
        tlbf_qp_solution_alloc(&cold, 30, 0, 4, &err);
        tlbf_qp_solution_alloc(&warm, 30, 0, 4, &err);
        tlbf_qp_solution_alloc(&prev, 30, 0, 4, &err);
        tlbf_qp_workspace *wc = tlbf_qp_alloc(sv, 30, 0, 4, NULL, &err);
        tlbf_qp_workspace *ww = tlbf_qp_alloc(sv, 30, 0, 4, NULL, &err);
        assert_non_null(wc);
        assert_non_null(ww);
        assert_int_equal(tlbf_qp_solve(wc, &e.p, &prev, &err), 0);
        int reused = 0;
        for (int step = 1; step <= 6; ++step) {
            double *tau = (double *)e.p.beq;
            for (int j = 0; j < 4; ++j)
                tau[j] = tau0[j] * (1.0 + 0.01 * step);
            tlbf_qp_options o;
            tlbf_qp_options_default(&o);
            o.x0 = prev.x;
            o.working_set0 = prev.working_set;
            tlbf_qp_set_options(ww, &o);
            assert_int_equal(tlbf_qp_solve(wc, &e.p, &cold, &err), 0);
            assert_int_equal(tlbf_qp_solve(ww, &e.p, &warm, &err), 0);
            double t = sv == TLBF_QP_IPOPT ? 1e-6 : 1e-10;
            for (int j = 0; j < 30; ++j)
                assert_true(fabs(cold.x[j] - warm.x[j]) < t);
            assert_true(fabs(cold.objective - warm.objective) < t * fmax(1, fabs(cold.objective)));
            reused += sv != TLBF_QP_IPOPT && warm.iterations == 0;
            memcpy(prev.x, warm.x, sizeof(double) * 30);
            memcpy(prev.working_set, warm.working_set, sizeof(int) * 60);
        }
        /* small steps keep the active set: the warm start is taken most of the time */
        if (sv != TLBF_QP_IPOPT) assert_true(reused >= 3);
        memcpy((double *)e.p.beq, tau0, sizeof(double) * 4);
        tlbf_qp_free(wc);
        tlbf_qp_free(ww);
        tlbf_qp_solution_free(&cold);
        tlbf_qp_solution_free(&warm);
        tlbf_qp_solution_free(&prev);
    }
    free(tau0);
    tlbf_qp_effort_free(&e);
}

/* -------------------------------------------------------- literal variant */

static void test_literal_variant(void **state)
{
    (void)state;
    /* The literal sphere (eqs. 59-60) returns a point of the slab polytope
     * |B^T a - tau| <= eps ||B_k||, 0 <= a <= 1: so its objective is at least the
     * slab problem's optimum (computed by the reference), and it is reported
     * whatever its gap to the exact optimum (MATH 8.7: it stalls). */
    for (int i = 0; i < 6; ++i) {
        tlbf_qp_effort e;
        tlbf_error err = {0};
        assert_int_equal(tlbf_qp_effort_generate(&e, 10, 2, TLBF_QPF_TYPICAL, 77 + i, &err), 0);
        const int r = 10, k = 2;
        tlbf_qp_options o;
        tlbf_qp_options_default(&o);
        tlbf_qp_solution s;
        int rc = solve(TLBF_QP_SPHERE_LITERAL, &e.p, &o, &s);
        /* its slab point misses the equalities: a stop before the iteration
         * limit fails the certificate (docs/qp.md, "inaccurate") */
        assert_true(rc == TLBF_ETOLERANCE || rc == TLBF_EMAXITER);
        /* slab problem as inequalities */
        double A[4 * 10], b[4];
        for (int q = 0; q < k; ++q) {
            double nr = 0.0;
            for (int j = 0; j < r; ++j) {
                double v = e.p.Aeq[q + j * k];
                A[q + j * 2 * k] = v;
                A[k + q + j * 2 * k] = -v;
                nr += v * v;
            }
            b[q] = e.p.beq[q] + o.slab_eps * sqrt(nr);
            b[k + q] = -(e.p.beq[q] - o.slab_eps * sqrt(nr));
            double res = -e.p.beq[q];
            for (int j = 0; j < r; ++j)
                res += e.p.Aeq[q + j * k] * s.x[j];
            assert_true(fabs(res) <= o.slab_eps * sqrt(nr) * (1 + 1e-9));
        }
        for (int j = 0; j < r; ++j)
            assert_true(s.x[j] >= -1e-12 && s.x[j] <= 1 + 1e-12);
        tlbf_qp_problem slab = {.n = r,
                                .m_ineq = 2 * k,
                                .A = A,
                                .lda = 2 * k,
                                .b = b,
                                .lb = e.p.lb,
                                .ub = e.p.ub,
                                .ldaeq = 1,
                                .ldh = r};
        tlbf_qp_solution ref;
        assert_int_equal(solve(TLBF_QP_ACTIVE_SET, &slab, NULL, &ref), 0);
        assert_true(s.objective >= ref.objective - 1e-12);
        print_message("literal sphere, instance %d: objective %.6g, slab optimum %.6g, "
                      "%d iterations\n",
                      i, s.objective, ref.objective, s.iterations);
        tlbf_qp_solution_free(&ref);
        tlbf_qp_solution_free(&s);
        tlbf_qp_effort_free(&e);
    }
}

/* -------------------------------------------------------- reserves */

static void test_reserve_fallback(void **state)
{
    (void)state;
    tlbf_qp_effort e;
    tlbf_error err = {0};
    assert_int_equal(tlbf_qp_effort_generate(&e, 16, 3, TLBF_QPF_INFEASIBLE, 31, &err), 0);
    size_t ns = tlbf_qp_reserve_storage(&e.p);
    double *st = malloc(sizeof(double) * ns);
    tlbf_qp_problem rp;
    const double w = 1e3;
    assert_int_equal(tlbf_qp_reserve_problem(&e.p, w, &rp, st, &err), 0);
    assert_int_equal(rp.n, 16 + 3);
    tlbf_qp_solution a, b;
    assert_int_equal(solve(TLBF_QP_ACTIVE_SET, &rp, NULL, &a), 0);
    assert_int_equal(solve(TLBF_QP_SPHERE, &rp, NULL, &b), 0);
    assert_true(fabs(a.objective - b.objective) <= 1e-9 * fabs(a.objective));
    /* B^T a + r = tau, and the KKT identity r = -l_eq / w */
    for (int q = 0; q < 3; ++q) {
        double res = -e.p.beq[q] + b.x[16 + q];
        for (int j = 0; j < 16; ++j)
            res += e.p.Aeq[q + j * 3] * b.x[j];
        assert_true(fabs(res) < 1e-9 * fmax(1, fabs(e.p.beq[q])));
        assert_true(fabs(b.x[16 + q] + b.lambda_eq[q] / w) < 1e-9 * fmax(1, fabs(b.x[16 + q])));
    }
    /* some reserve is needed: the muscles cannot produce tau */
    double rn = 0;
    for (int q = 0; q < 3; ++q)
        rn += fabs(b.x[16 + q]);
    assert_true(rn > 1e-3);
    tlbf_qp_solution_free(&a);
    tlbf_qp_solution_free(&b);
    free(st);
    tlbf_qp_effort_free(&e);
}

/* -------------------------------------------------------- dependent equality rows */

/* solve with every solver that answers exactly here and compare with the
 * closed form x*, objective z* (and the multipliers where they are unique) */
static void expect_exact(const tlbf_qp_problem *p, const double *xs, double zs, double tol_x)
{
    /* sphere, sphere run to its own termination, reference, Ipopt */
    const tlbf_qp_solver solvers[4] = {TLBF_QP_SPHERE, TLBF_QP_SPHERE, TLBF_QP_ACTIVE_SET,
                                       TLBF_QP_IPOPT};
    tlbf_qp_options conv;
    tlbf_qp_options_default(&conv);
    conv.max_iter = 200;
    conv.tol = 1e-9;
    for (int k = 0; k < 4; ++k) {
        tlbf_qp_solution s;
        tlbf_error err = {0};
        assert_int_equal(tlbf_qp_solution_alloc(&s, p->n, p->m_ineq, p->m_eq, &err), 0);
        int rc = tlbf_qp_solve_once(solvers[k], p, k == 1 ? &conv : NULL, &s, &err);
        if (rc) print_message("%s: %s\n", tlbf_qp_solver_name(solvers[k]), err.message);
        assert_int_equal(rc, 0);
        assert_int_equal(s.status, TLBF_QP_OPTIMAL);
        double t = solvers[k] == TLBF_QP_IPOPT ? 1e-7 : tol_x;
        for (int j = 0; j < p->n; ++j)
            assert_near(s.x[j], xs[j], t);
        assert_near_rel(s.objective, zs, t, 1.0);
        /* the certificate holds on the full problem, dropped rows included */
        assert_true(tlbf_qp_kkt_max(&s.kkt) <= TLBF_QP_DEFAULT_KKT_TOL);
        tlbf_qp_solution_free(&s);
    }
}

static void test_more_equalities_than_variables(void **state)
{
    (void)state;
    /* the problem: x = (1, 1) is forced by rows 0 and 1; row 2 = row 0 +
     * row 1 agrees. z = 1/2 (1 + 1) + (1 + 1) = 3 */
    double f[2] = {1, 1}, Aeq[6] = {1, 0, 1, 0, 1, 1}, beq[3] = {1, 1, 2}, xs[2] = {1, 1};
    tlbf_qp_problem p = {
        .n = 2, .m_eq = 3, .f = f, .Aeq = Aeq, .ldaeq = 3, .beq = beq, .lda = 1, .ldh = 2};
    expect_exact(&p, xs, 3.0, 1e-12);
    /* the literal variant relaxes the rows to slabs; it must not crash and not
     * claim an optimum the certificate rejects */
    tlbf_qp_solution s;
    int rc = solve(TLBF_QP_SPHERE_LITERAL, &p, NULL, &s);
    assert_true(rc == 0 || rc == TLBF_ETOLERANCE || rc == TLBF_EMAXITER);
    if (rc == 0) assert_true(tlbf_qp_kkt_max(&s.kkt) <= TLBF_QP_DEFAULT_KKT_TOL);
    tlbf_qp_solution_free(&s);
    /* inconsistent: beq[2] = 3 while rows 0 + 1 give 2 */
    beq[2] = 3;
    for (int k = 0; k < 4; ++k) {
        tlbf_error err = {0};
        assert_int_equal(tlbf_qp_solution_alloc(&s, 2, 0, 3, &err), 0);
        assert_int_equal(tlbf_qp_solve_once(ALL[k], &p, NULL, &s, &err), TLBF_EINFEASIBLE);
        assert_int_equal(s.status, TLBF_QP_INFEASIBLE);
        assert_non_null(strstr(err.message,
                               "equality rows conflict: row 2 of Aeq is 1 x row 0 "
                               "+ 1 x row 1, but beq[2] = 3 where those rows give 2 "
                               "(off by 1)"));
        tlbf_qp_solution_free(&s);
    }
}

static void test_duplicated_and_combined_rows(void **state)
{
    (void)state;
    /* min 1/2 ||x||^2 s.t. x0 + x1 + x2 = 3 (three times: duplicated and
     * scaled) and x0 - x1 = 0, plus the row 2 (x0 + x1 + x2) + 3 (x0 - x1) = 6,
     * 0 <= x <= 5: x* = (1, 1, 1), z* = 3/2 */
    enum { N = 3, M = 5 };
    double Aeq[M * N], beq[M] = {3, 3, 0, 6, 6}, lb[N] = {0, 0, 0}, ub[N] = {5, 5, 5};
    const double rows[M][N] = {{1, 1, 1}, {1, 1, 1}, {1, -1, 0}, {2, 2, 2}, {5, -1, 2}};
    for (int k = 0; k < M; ++k)
        for (int j = 0; j < N; ++j)
            Aeq[k + j * M] = rows[k][j];
    double xs[N] = {1, 1, 1};
    tlbf_qp_problem p = {.n = N,
                         .m_eq = M,
                         .Aeq = Aeq,
                         .ldaeq = M,
                         .beq = beq,
                         .lb = lb,
                         .ub = ub,
                         .lda = 1,
                         .ldh = N};
    expect_exact(&p, xs, 1.5, 1e-12);
    /* with a bound active: x2 <= 0.5 moves the answer to x0 = x1 = 1.25,
     * x2 = 0.5 (the two independent rows, the bound as the third equation) */
    ub[2] = 0.5;
    double xs2[N] = {1.25, 1.25, 0.5};
    expect_exact(&p, xs2, 0.5 * (1.25 * 1.25 * 2 + 0.25), 1e-12);
    /* the dropped rows get multiplier 0 and the kept ones carry the force:
     * stationarity x + Aeq^T l - l_lo + l_up = 0 (checked by the certificate)
     * with l_eq[1] = l_eq[3] = l_eq[4] = 0 */
    tlbf_qp_solution s;
    assert_int_equal(solve(TLBF_QP_ACTIVE_SET, &p, NULL, &s), 0);
    assert_near(s.lambda_eq[1], 0.0, 0.0);
    assert_near(s.lambda_eq[3], 0.0, 0.0);
    assert_near(s.lambda_eq[4], 0.0, 0.0);
    /* x0 + l0 + l2 = 0, x1 + l0 - l2 = 0: l0 = -1.25, l2 = 0 */
    assert_near(s.lambda_eq[0], -1.25, 1e-12);
    assert_near(s.lambda_eq[2], 0.0, 1e-12);
    tlbf_qp_solution_free(&s);
    /* a combination that misses: row 4 asks 7 where the others give 6 */
    ub[2] = 5;
    beq[4] = 7;
    for (int k = 0; k < 4; ++k) {
        tlbf_error err = {0};
        assert_int_equal(tlbf_qp_solution_alloc(&s, N, 0, M, &err), 0);
        assert_int_equal(tlbf_qp_solve_once(ALL[k], &p, NULL, &s, &err), TLBF_EINFEASIBLE);
        assert_non_null(strstr(err.message, "equality rows conflict: row 4 of Aeq is"));
        assert_non_null(strstr(err.message, "but beq[4] = 7 where those rows give 6 (off by 1)"));
        tlbf_qp_solution_free(&s);
    }
}

/* -------------------------------------------------------- failures carry their cause */

static void test_failure_messages(void **state)
{
    (void)state;
    /* an all-zero equality row with beq != 0: named, for every solver */
    double Aeq[2] = {0, 0}, beq = 1;
    tlbf_qp_problem p = {
        .n = 2, .m_eq = 1, .Aeq = Aeq, .ldaeq = 1, .beq = &beq, .lda = 1, .ldh = 2};
    for (int k = 0; k < 4; ++k) {
        tlbf_qp_solution s;
        tlbf_error err = {0};
        assert_int_equal(tlbf_qp_solution_alloc(&s, 2, 0, 1, &err), 0);
        assert_int_equal(tlbf_qp_solve_once(ALL[k], &p, NULL, &s, &err), TLBF_EINFEASIBLE);
        char want[256];
        snprintf(want, sizeof want,
                 "qp (%s): the constraints admit no point (infeasible "
                 "problem): equality row 0 of Aeq is all zeros but beq[0] = 1",
                 tlbf_qp_solver_name(ALL[k]));
        assert_string_equal(err.message, want);
        tlbf_qp_solution_free(&s);
    }
    /* the reference solver's own verdict names the constraint: x0 + x1 <= -1
     * with x >= 0 */
    double A[2] = {1, 1}, b = -1, lb[2] = {0, 0};
    tlbf_qp_problem q = {
        .n = 2, .m_ineq = 1, .A = A, .lda = 1, .b = &b, .lb = lb, .ldaeq = 1, .ldh = 2};
    tlbf_qp_solution s;
    tlbf_error err = {0};
    assert_int_equal(tlbf_qp_solution_alloc(&s, 2, 1, 0, &err), 0);
    assert_int_equal(tlbf_qp_solve_once(TLBF_QP_ACTIVE_SET, &q, NULL, &s, &err), TLBF_EINFEASIBLE);
    assert_non_null(strstr(err.message, "qp (active-set): the constraints admit no point"));
    assert_non_null(strstr(err.message, "cannot be met together with the constraints held"));
    /* the iteration limit, with the limit in the message (a message that once
     * was formatted into itself) */
    tlbf_qp_options o;
    tlbf_qp_options_default(&o);
    o.max_iter = 1;
    double f[2] = {-3, -3}, ub[2] = {1, 1};
    tlbf_qp_problem r = {.n = 2, .f = f, .lb = lb, .ub = ub, .lda = 1, .ldaeq = 1, .ldh = 2};
    tlbf_qp_solution_free(&s);
    assert_int_equal(tlbf_qp_solution_alloc(&s, 2, 0, 0, &err), 0);
    assert_int_equal(tlbf_qp_solve_once(TLBF_QP_ACTIVE_SET, &r, &o, &s, &err), TLBF_EMAXITER);
    assert_string_equal(err.message,
                        "qp (active-set): iteration limit reached after 2 "
                        "iterations: no optimum after 1 iterations");
    /* Ipopt's status in words: one iteration allowed */
    assert_int_equal(tlbf_qp_solve_once(TLBF_QP_IPOPT, &r, &o, &s, &err), TLBF_EMAXITER);
    assert_non_null(strstr(err.message, "Ipopt: the iteration limit was reached (status -1)"));
    tlbf_qp_solution_free(&s);
}

static void test_magnitudes_rejected(void **state)
{
    (void)state;
    double f[2] = {1e308, 1};
    tlbf_qp_problem p = {.n = 2, .f = f, .lda = 1, .ldaeq = 1, .ldh = 2};
    tlbf_error err = {0};
    assert_int_equal(tlbf_qp_validate(&p, &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "qp: f[0] = 1e+308 is too large (|value| > 1e+100: the "
                        "objective's products would overflow double precision); "
                        "rescale the problem");
    f[0] = 1;
    double ub[2] = {1, -2e200};
    p.ub = ub;
    assert_int_equal(tlbf_qp_validate(&p, &err), TLBF_EINVAL);
    assert_non_null(strstr(err.message, "qp: ub[1] = -2e+200 is too large"));
}

/* -------------------------------------------------------- the property test */

/* 300 seeded random problems of every shape (tests/qp_random.c): every solver
 * against the reference's objective (1e-8 relative) and the certificate; the
 * infeasible ones reported infeasible by every solver */
/* Effort QPs whose optimum is small (objectives 1e-8 .. 1e-2: low demands
 * on strong muscles), where Ipopt's absolute tolerances once stopped 1e-4
 * (relative) above the optimum with every residual below 1e-10. Reference:
 * the active-set solver (exact, certified). Ipopt as configured must reach
 * 1e-8 relative objective on all of them; run with the old configuration
 * (one pass, tol 1e-10: opt.tol set disables the rescaled second run), an
 * answer may be refused by the certificate, but never called optimal when
 * it is off by more than 1e-8. */
static void test_ipopt_small_effort_objectives(void **state)
{
    (void)state;
    rng_state = 12345;
    int old_refused = 0, old_far = 0;
    for (int t = 0; t < 80; ++t) {
        const int n = 10 + (int)(50 * urand()), k = 3 + (int)(4 * urand());
        double Aeq[60 * 6], beq[6], lb[60], ub[60], a[60];
        const double level = pow(10.0, -1.0 - 3.0 * urand());
        for (int j = 0; j < n; ++j) {
            lb[j] = 0.0;
            ub[j] = 1.0;
            a[j] = urand() < 0.5 ? 0.0 : level * urand();
        }
        for (int i = 0; i < k; ++i) {
            beq[i] = 0.0;
            for (int j = 0; j < n; ++j) {
                Aeq[i + j * k] = 100.0 * (urand() - 0.5) * urand(); /* moment arm x F */
                beq[i] += Aeq[i + j * k] * a[j];
            }
        }
        tlbf_qp_problem p = {.n = n, .m_eq = k, .Aeq = Aeq, .ldaeq = k, .beq = beq, .lb = lb,
                             .ub = ub, .lda = 1, .ldh = n};
        tlbf_qp_solution ref, ip, old;
        assert_int_equal(solve(TLBF_QP_ACTIVE_SET, &p, NULL, &ref), 0);
        int rc = solve(TLBF_QP_IPOPT, &p, NULL, &ip);
        if (rc) print_message("problem %d: ipopt returned %d\n", t, rc);
        assert_int_equal(rc, 0);
        assert_near_rel(ip.objective, ref.objective, 1e-8, 0.0);
        tlbf_qp_options o;
        tlbf_qp_options_default(&o);
        o.tol = 1e-10;
        rc = solve(TLBF_QP_IPOPT, &p, &o, &old);
        const double off = fabs(old.objective - ref.objective) / fabs(ref.objective);
        if (rc == 0)
            assert_below(off, 1e-8);
        else
            ++old_refused;
        /* Ipopt's own point (raw_objective, before the crossover that now
         * repairs most of them) */
        if (fabs(old.raw_objective - ref.objective) / fabs(ref.objective) > 1e-8) ++old_far;
        tlbf_qp_solution_free(&ref);
        tlbf_qp_solution_free(&ip);
        tlbf_qp_solution_free(&old);
    }
    print_message("single-pass Ipopt (tol 1e-10): %d of 80 points more than 1e-8 off, %d "
                  "answers refused by the certificate\n",
                  old_far, old_refused);
    assert_true(old_far > 0); /* the case this guards against does arise */
}

static void test_random_property(void **state)
{
    (void)state;
    tlbf_qp_options conv;
    tlbf_qp_options_default(&conv);
    conv.max_iter = 200;
    conv.tol = 1e-9;
    int feasible = 0, infeasible = 0, dependent = 0, wide = 0;
    for (uint64_t seed = 0; seed < 300; ++seed) {
        qp_random_shape sh;
        qp_random_problem q;
        tlbf_error err = {0};
        qp_random_shape_from_seed(seed, &sh);
        assert_int_equal(qp_random_build(&sh, seed, &q, &err), 0);
        const tlbf_qp_problem *p = &q.p;
        dependent += q.shape.m_dep > 0;
        wide += q.shape.m_eq > q.shape.n;
        tlbf_qp_solution ref;
        int rc = solve(TLBF_QP_ACTIVE_SET, p, NULL, &ref);
        if (!q.expected_feasible) {
            ++infeasible;
            tlbf_qp_solution_free(&ref);
            for (int k = 0; k < 4; ++k) {
                tlbf_qp_solution s;
                int r2 = solve(ALL[k], p, NULL, &s);
                if (r2 != TLBF_EINFEASIBLE)
                    print_message("seed %d (kind %d, n %d, m_eq %d, m_ineq %d): %s returned %d\n",
                                  (int)seed, (int)q.shape.infeasible, p->n, p->m_eq, p->m_ineq,
                                  tlbf_qp_solver_name(ALL[k]), r2);
                assert_int_equal(r2, TLBF_EINFEASIBLE);
                assert_int_equal(s.status, TLBF_QP_INFEASIBLE);
                tlbf_qp_solution_free(&s);
            }
            qp_random_free(&q);
            continue;
        }
        ++feasible;
        if (rc) print_message("seed %d: reference returned %d\n", (int)seed, rc);
        assert_int_equal(rc, 0);
        assert_true(tlbf_qp_kkt_max(&ref.kkt) <= TLBF_QP_DEFAULT_KKT_TOL);
        for (int k = 0; k < 4; ++k) {
            if (ALL[k] == TLBF_QP_ACTIVE_SET) continue;
            for (int variant = 0; variant < (ALL[k] == TLBF_QP_SPHERE ? 2 : 1); ++variant) {
                tlbf_qp_solution s;
                int r2 = solve(ALL[k], p, variant ? &conv : NULL, &s);
                if (ALL[k] == TLBF_QP_SPHERE_LITERAL) {
                    /* slabs instead of equalities, no polish: whatever it returns,
                     * "optimal" only with the certificate */
                    if (!(r2 == 0 || r2 == TLBF_ETOLERANCE || r2 == TLBF_EMAXITER ||
                          r2 == TLBF_ENUMERIC))
                        print_message("seed %d (n %d, m_eq %d [%d dependent], m_ineq %d, H %d, "
                                      "bounds %d): literal returned %d\n",
                                      (int)seed, p->n, p->m_eq, q.shape.m_dep, p->m_ineq,
                                      (int)q.shape.h, q.shape.bounds, r2);
                    assert_true(r2 == 0 || r2 == TLBF_ETOLERANCE || r2 == TLBF_EMAXITER ||
                                r2 == TLBF_ENUMERIC);
                    if (r2 == 0) assert_true(tlbf_qp_kkt_max(&s.kkt) <= TLBF_QP_DEFAULT_KKT_TOL);
                    tlbf_qp_solution_free(&s);
                    continue;
                }
                if (r2)
                    print_message("seed %d (n %d, m_eq %d [%d dependent], m_ineq %d, H %d): "
                                  "%s%s returned %d: kkt %.3g %.3g %.3g %.3g\n",
                                  (int)seed, p->n, p->m_eq, q.shape.m_dep, p->m_ineq,
                                  (int)q.shape.h, tlbf_qp_solver_name(ALL[k]),
                                  variant ? " (converged)" : "", r2, s.kkt.stationarity,
                                  s.kkt.primal, s.kkt.dual, s.kkt.complementarity);
                assert_int_equal(r2, 0);
                assert_true(tlbf_qp_kkt_max(&s.kkt) <= TLBF_QP_DEFAULT_KKT_TOL);
                assert_near_rel(s.objective, ref.objective, 1e-8, 1.0);
                tlbf_qp_solution_free(&s);
            }
        }
        tlbf_qp_solution_free(&ref);
        qp_random_free(&q);
    }
    print_message("random QPs: %d feasible, %d infeasible, %d with dependent rows, %d with "
                  "more rows than variables\n",
                  feasible, infeasible, dependent, wide);
    /* the generator really covers the shapes */
    assert_true(infeasible >= 30);
    assert_true(dependent >= 50);
    assert_true(wide >= 10);
}

/* -------------------------------------------------------- API errors */

static void test_bad_input_api(void **state)
{
    (void)state;
    tlbf_error err = {0};
    double f[2] = {1, 1}, lb[2] = {0, 2}, ub[2] = {1, 1};
    tlbf_qp_problem p = {.n = 2, .f = f, .lb = lb, .ub = ub, .lda = 1, .ldaeq = 1, .ldh = 2};
    assert_int_equal(tlbf_qp_validate(&p, &err), TLBF_EINVAL);
    assert_non_null(strstr(err.message, "lb[1]"));
    lb[1] = 0;
    f[1] = NAN;
    assert_int_equal(tlbf_qp_validate(&p, &err), TLBF_ENUMERIC);
    assert_non_null(strstr(err.message, "f[1]"));
    f[1] = 1;
    double H[4] = {1, 2, 2, 1};
    p.H = H;
    tlbf_qp_solution s;
    for (int k = 0; k < 4; ++k) {
        tlbf_qp_solution_alloc(&s, 2, 0, 0, &err);
        assert_int_equal(tlbf_qp_solve_once(ALL[k], &p, NULL, &s, &err), TLBF_EINVAL);
        assert_non_null(strstr(err.message, "not positive definite"));
        tlbf_qp_solution_free(&s);
    }
    /* a workspace too small */
    tlbf_qp_workspace *w = tlbf_qp_alloc(TLBF_QP_SPHERE, 1, 0, 0, NULL, &err);
    assert_non_null(w);
    tlbf_qp_solution_alloc(&s, 2, 0, 0, &err);
    p.H = NULL;
    assert_int_equal(tlbf_qp_solve(w, &p, &s, &err), TLBF_EINVAL);
    assert_non_null(strstr(err.message, "larger than the workspace"));
    tlbf_qp_solution_free(&s);
    tlbf_qp_free(w);
}

/* Phase-I once read a rounding-level rate (1e-32) of a facet along its
 * direction as an unbounded inscribed radius and stepped 7e29; the polish then
 * started from noise and returned the minimum on the equalities, which
 * ignores ub[2] (tests/fuzz/regressions/qp/sphere_phase1_flat_slope.json).
 * Closed form: the equalities fix x3 = -5 and then x0 = -5; with x2 at its
 * upper bound -5, stationarity in x1 gives 2.5 x1 + 2 x2 = 25, x1 = 14, and in
 * x2 the bound's multiplier 19.5; objective 148.75. */
static void test_phase_one_flat_rate(void **state)
{
    (void)state;
    double H[16] = {1.5, 1, 1, 1, 1, 2.5, 2, 2, 1, 2, 3.5, 3, 1, 2, 3, 4.5};
    double f[4] = {-10, -10, -10, -10};
    double A[4] = {0.69411764705882373, -3, 0, 0}, b[1] = {11.52941176470588};
    /* rows 0 and 1 equal (the reduction drops one) */
    double Aeq[12] = {0, 0, -1.3529411764705883, 0, 0, 0, 0, 0, 0, -3, -3, -0.17647058823529393};
    double beq[3] = {15, 15, 7.6470588235294112};
    double lb[4] = {-INFINITY, -INFINITY, -INFINITY, -5};
    double ub[4] = {-4.9882352941176471, INFINITY, -5, INFINITY};
    tlbf_qp_problem p = {.n = 4,
                         .H = H,
                         .ldh = 4,
                         .f = f,
                         .m_ineq = 1,
                         .A = A,
                         .lda = 1,
                         .b = b,
                         .m_eq = 3,
                         .Aeq = Aeq,
                         .ldaeq = 3,
                         .beq = beq,
                         .lb = lb,
                         .ub = ub};
    const double xs[4] = {-5, 14, -5, -5};
    for (int k = 0; k < 2; ++k) {
        tlbf_qp_solution s;
        assert_int_equal(solve(EXACT[k], &p, NULL, &s), 0);
        for (int j = 0; j < 4; ++j)
            assert_near(s.x[j], xs[j], 1e-9);
        assert_near(s.lambda_upper[2], 19.5, 1e-8);
        assert_near(s.objective, 148.75, 1e-9);
        assert_below(tlbf_qp_kkt_max(&s.kkt), 1e-9);
        tlbf_qp_solution_free(&s);
    }
}

/* An equality row of norm 1e-15 is a constraint like any other: the active-set
 * solver once took it for dependent (its test is absolute) and left it out
 * (tests/fuzz/regressions/qp/active_set_tiny_equality_row.json); the solvers
 * now see every row normalized. min 1/2 |x|^2 - x0 s.t. 1e-15 (x0 - x1) = 0:
 * x = (1/2, 1/2), objective -1/4, and stationarity x0 - 1 + 1e-15 l = 0 gives
 * l = 5e14 (without the row: x = (1, 0), objective -1/2). */
static void test_tiny_equality_row(void **state)
{
    (void)state;
    double f[2] = {-1, 0}, Aeq[2] = {1e-15, -1e-15}, beq[1] = {0};
    tlbf_qp_problem p = {
        .n = 2, .f = f, .m_eq = 1, .Aeq = Aeq, .ldaeq = 1, .beq = beq, .lda = 1, .ldh = 2};
    for (int k = 0; k < 2; ++k) {
        tlbf_qp_solution s;
        assert_int_equal(solve(EXACT[k], &p, NULL, &s), 0);
        assert_near(s.x[0], 0.5, 1e-12);
        assert_near(s.x[1], 0.5, 1e-12);
        assert_near(s.objective, -0.25, 1e-12);
        assert_near_rel(s.lambda_eq[0], 5e14, 1e-9, 1.0);
        assert_below(tlbf_qp_kkt_max(&s.kkt), 1e-9);
        tlbf_qp_solution_free(&s);
    }
}

/* Rows 1 and 2 (x >= -b1 / 3) and row 4 (x <= b4 / a4, the same point) pin the
 * one variable from both sides, row 0 is all zeros: Ipopt ends at the edge of
 * an empty interior with complementarity 1e-4, and the crossover's EQP on its
 * suggested working set (three dependent rows) failed, so the answer was
 * "inaccurate" (tests/fuzz/regressions/qp/ipopt_pinned_vertex_crossover.json).
 * The crossover continues as the primal active-set method from Ipopt's point;
 * the answer is x = -b1 / 3, the active-set reference's. */
static void test_ipopt_pinned_vertex(void **state)
{
    (void)state;
    double H[1] = {0.01}, f[1] = {-5.6078431372549016}, lb[1] = {-4.9725490196078432},
           ub[1] = {INFINITY};
    double A[5] = {0, -3, -3, -2.9764705882352942, 1.6823529411764708};
    double b[5] = {0, 14.882352941176471, 14.882352941176471, 16.589158016147636,
                   -8.3457900807381797};
    tlbf_qp_problem p = {.n = 1,
                         .H = H,
                         .ldh = 1,
                         .f = f,
                         .m_ineq = 5,
                         .A = A,
                         .lda = 5,
                         .b = b,
                         .lb = lb,
                         .ub = ub,
                         .ldaeq = 1};
    tlbf_qp_solution ref, s;
    assert_int_equal(solve(TLBF_QP_ACTIVE_SET, &p, NULL, &ref), 0);
    assert_near(ref.x[0], -b[1] / 3.0, 1e-12);
    assert_int_equal(solve(TLBF_QP_IPOPT, &p, NULL, &s), 0);
    assert_near(s.x[0], -b[1] / 3.0, 1e-12);
    assert_near_rel(s.objective, ref.objective, 1e-12, 1.0);
    assert_below(tlbf_qp_kkt_max(&s.kkt), 1e-8);
    tlbf_qp_solution_free(&s);
    tlbf_qp_solution_free(&ref);
}

/* Every QP the fuzzer found a solver wrong on (tests/fuzz/regressions/qp/)
 * stays fixed: the exact solvers and Ipopt either all call it infeasible or
 * all return "optimal" at the same objective, and the certificate holds. */
static void test_fuzz_regressions(void **state)
{
    (void)state;
    static const char *files[] = {"active_set_degenerate_crossover.json",
                                  "active_set_dependent_eq.json",
                                  "active_set_tiny_equality_row.json",
                                  "active_set_false_infeasible.json",
                                  "active_set_near_feasible_crossover.json",
                                  "active_set_wide_eq_overflow.json",
                                  "eqred_rounding_level_rows.json",
                                  "ipopt_fixed_variable_kkt.json",
                                  "ipopt_infeasible_zero_row_maxiter.json",
                                  "ipopt_pinned_vertex_crossover.json",
                                  "ipopt_zero_rows_objective.json",
                                  "literal_outside_slab.json",
                                  "sphere_centering_stale_distances.json",
                                  "sphere_fallback_stale_multipliers.json",
                                  "sphere_false_infeasible.json",
                                  "sphere_fixed_bound_normal.json",
                                  "sphere_phase1_flat_slope.json"};
    static const tlbf_qp_solver solvers[] = {TLBF_QP_ACTIVE_SET, TLBF_QP_SPHERE, TLBF_QP_IPOPT};
    for (size_t k = 0; k < sizeof files / sizeof *files; ++k) {
        char rel[256];
        snprintf(rel, sizeof rel, "tests/fuzz/regressions/qp/%s", files[k]);
        tlbf_qp_owned q;
        tlbf_error err = {0};
        assert_int_equal(tlbf_qp_read_json(tlbf_test_source(rel), &q, &err), 0);
        int status[3];
        double objective[3];
        for (int j = 0; j < 3; ++j) {
            tlbf_qp_solution s;
            solve(solvers[j], &q.p, NULL, &s);
            status[j] = s.status;
            objective[j] = s.objective;
            if (s.status == TLBF_QP_OPTIMAL) {
                tlbf_qp_kkt kkt;
                tlbf_qp_kkt_check(&q.p, &s, &kkt);
                assert_below(tlbf_qp_kkt_max(&kkt), 1e-8);
            }
            tlbf_qp_solution_free(&s);
        }
        print_message("%s: active-set %s %.17g, sphere %s, ipopt %s\n", files[k],
                      tlbf_qp_status_name(status[0]), objective[0], tlbf_qp_status_name(status[1]),
                      tlbf_qp_status_name(status[2]));
        /* feasible by construction (the fuzzer's known point): no solver may refuse it */
        if (strncmp(files[k], "eqred_", 6) == 0 || strstr(files[k], "_crossover"))
            assert_int_equal(status[0], TLBF_QP_OPTIMAL);
        for (int j = 1; j < 3; ++j) {
            assert_int_equal(status[j], status[0]);
            if (status[0] == TLBF_QP_OPTIMAL)
                assert_near_rel(objective[j], objective[0], 1e-8, 1.0);
        }
        tlbf_qp_owned_free(&q);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_unconstrained_inside_box),
        cmocka_unit_test(test_every_bound_active),
        cmocka_unit_test(test_single_equality_closed_form),
        cmocka_unit_test(test_quadprog_example),
        cmocka_unit_test(test_random_general_all_solvers),
        cmocka_unit_test(test_multipliers_are_sensitivities),
        cmocka_unit_test(test_random_effort_qps),
        cmocka_unit_test(test_infeasible_detected),
        cmocka_unit_test(test_degenerate_columns),
        cmocka_unit_test(test_warm_start_same_answer),
        cmocka_unit_test(test_literal_variant),
        cmocka_unit_test(test_reserve_fallback),
        cmocka_unit_test(test_bad_input_api),
        cmocka_unit_test(test_more_equalities_than_variables),
        cmocka_unit_test(test_duplicated_and_combined_rows),
        cmocka_unit_test(test_failure_messages),
        cmocka_unit_test(test_magnitudes_rejected),
        cmocka_unit_test(test_random_property),
        cmocka_unit_test(test_ipopt_small_effort_objectives),
        cmocka_unit_test(test_fuzz_regressions),
        cmocka_unit_test(test_phase_one_flat_rate),
        cmocka_unit_test(test_tiny_equality_row),
        cmocka_unit_test(test_ipopt_pinned_vertex),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
