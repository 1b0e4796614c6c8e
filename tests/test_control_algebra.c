/* test_control_algebra.c - the constrained operational-space algebra
 * (core/control/control.c) on random SPD M and full-rank Phi, J: the identities of
 * docs/math.md sec. 2, 4 and 11 to 1e-12, the torque of (39) against (26), the
 * closed loop through an independently solved KKT system (xddot = f*,
 * S_p tau = 0, lambda = alpha + rho - nu), the reduced-coordinate computation
 * of MATH 5.3 (E basis) to 1e-9, and the rank checks. */
#include "tlbf_test_util.h"

#include "tlbf_control.h"

#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define IDX(i, j, ld) ((size_t)(i) + (size_t)(j) * (size_t)(ld))
#define TOL 1e-12

/* ---------------------------------------------------------------- helpers */

static unsigned long long rng_state = 88172645463325252ULL;
static double urand(void) /* xorshift64*, uniform in [-1, 1) */
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    unsigned long long r = rng_state * 2685821657736338717ULL;
    return (double)(r >> 11) / 9007199254740992.0 * 2.0 - 1.0;
}

static double *mat(int r, int c)
{
    double *a = calloc((size_t)(r > 0 ? r : 1) * (size_t)(c > 0 ? c : 1), sizeof(double));
    assert_non_null(a);
    return a;
}
static double *rnd(int r, int c)
{
    double *a = mat(r, c);
    for (int i = 0; i < r * c; ++i)
        a[i] = urand();
    return a;
}
/* C = op(A) op(B) */
static double *mul(const double *A, int ar, int ac, int ta, const double *B, int br, int bc, int tb)
{
    int m = ta ? ac : ar, kk = ta ? ar : ac, n = tb ? br : bc;
    int kb = tb ? bc : br;
    assert_int_equal(kk, kb);
    double *C = mat(m, n);
    cblas_dgemm(CblasColMajor, ta ? CblasTrans : CblasNoTrans, tb ? CblasTrans : CblasNoTrans, m, n,
                kk, 1.0, A, ar, B, br, 0.0, C, m);
    return C;
}
static double *eye(int n)
{
    double *a = mat(n, n);
    for (int i = 0; i < n; ++i)
        a[IDX(i, i, n)] = 1;
    return a;
}
static double maxabs(const double *a, int len)
{
    double m = 0;
    for (int i = 0; i < len; ++i)
        if (fabs(a[i]) > m) m = fabs(a[i]);
    return m;
}
/* max |A - B| / max(1, max |B|) */
static double rdiff(const double *A, const double *B, int len)
{
    double m = 0, s = 1;
    for (int i = 0; i < len; ++i) {
        if (fabs(A[i] - B[i]) > m) m = fabs(A[i] - B[i]);
        if (fabs(B[i]) > s) s = fabs(B[i]);
    }
    return m / s;
}
#define CHECK_SMALL(name, val, tol)                                                                \
    do {                                                                                           \
        double v_ = (val);                                                                         \
        print_message("  %-44s %.2e\n", name, v_);                                                 \
        assert_near(v_, 0.0, tol);                                                                 \
    } while (0)

/* Random SPD M = A A^T + n I */
static double *rand_spd(int n)
{
    double *A = rnd(n, n);
    double *M = mul(A, n, n, 0, A, n, n, 1);
    for (int i = 0; i < n; ++i)
        M[IDX(i, i, n)] += n;
    free(A);
    return M;
}
/* Explicit inverse by LU (an independent path from the workspace's Cholesky) */
static double *inverse(const double *A, int n)
{
    double *X = eye(n), *B = mat(n, n);
    memcpy(B, A, (size_t)n * n * sizeof(double));
    int *ip = calloc((size_t)n, sizeof(int));
    assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, n, n, B, n, ip, X, n), 0);
    free(ip);
    free(B);
    return X;
}
/* KKT forward dynamics: [M -Phi^T; Phi 0][qdd; lambda] = [tau - b - g; -Phidot u] */
static void kkt(int n, int mc, const double *M, const double *b, const double *g, const double *Phi,
                const double *Phidot_u, const double *tau, double *qdd, double *lambda)
{
    int N = n + mc;
    double *K = mat(N, N), *r = mat(N, 1);
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
            K[IDX(i, j, N)] = M[IDX(i, j, n)];
    for (int j = 0; j < mc; ++j)
        for (int i = 0; i < n; ++i) {
            K[IDX(i, n + j, N)] = -Phi[IDX(j, i, mc)];
            K[IDX(n + j, i, N)] = Phi[IDX(j, i, mc)];
        }
    for (int i = 0; i < n; ++i)
        r[i] = tau[i] - b[i] - g[i];
    for (int j = 0; j < mc; ++j)
        r[n + j] = -Phidot_u[j];
    int *ip = calloc((size_t)N, sizeof(int));
    assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, N, 1, K, N, ip, r, N), 0);
    memcpy(qdd, r, (size_t)n * sizeof(double));
    if (mc) memcpy(lambda, r + n, (size_t)mc * sizeof(double));
    free(ip);
    free(K);
    free(r);
}

typedef struct problem {
    int n, mc, k;
    double *M, *b, *g, *Phi, *Phidot_u, *J, *Jdot_u;
} problem;

static problem make_problem(int n, int mc, int k, int phidot)
{
    problem p = {n,         mc,         k,          rand_spd(n), rnd(n, 1),
                 rnd(n, 1), rnd(mc, n), rnd(mc, 1), rnd(k, n),   rnd(k, 1)};
    if (!phidot) memset(p.Phidot_u, 0, (size_t)(mc > 0 ? mc : 1) * sizeof(double));
    return p;
}
static void free_problem(problem *p)
{
    free(p->M);
    free(p->b);
    free(p->g);
    free(p->Phi);
    free(p->Phidot_u);
    free(p->J);
    free(p->Jdot_u);
}

static tlbf_control *computed(const problem *p)
{
    tlbf_control *c = NULL;
    tlbf_error err = {0};
    assert_int_equal(tlbf_control_alloc(p->n, p->mc, p->k, &c, &err), 0);
    int rc = tlbf_control_compute(c, p->M, p->b, p->g, p->Phi, p->Phidot_u, p->J, p->Jdot_u, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    return c;
}

/* ------------------------------------------------------------------ tests */

/* MATH 2: Lambda_Phi, Phibar, Theta, alpha, rho and their identities. */
static void test_constraint_space(void **state)
{
    (void)state;
    for (int trial = 0; trial < 3; ++trial) {
        int n = 13, mc = 6, k = 3;
        problem p = make_problem(n, mc, k, 1);
        tlbf_control *c = computed(&p);
        double *Mi = inverse(p.M, n);
        double *I_m = eye(mc), *I_n = eye(n);

        /* Lambda_Phi against (Phi M^-1 Phi^T)^-1 formed independently */
        double *PM = mul(p.Phi, mc, n, 0, Mi, n, n, 0);
        double *PMP = mul(PM, mc, n, 0, p.Phi, mc, n, 1);
        double *LP = inverse(PMP, mc);
        CHECK_SMALL("Lambda_Phi vs (Phi M^-1 Phi^T)^-1", rdiff(c->Lambda_Phi, LP, mc * mc), TOL);
        double *t = mul(p.Phi, mc, n, 0, c->Phibar, n, mc, 0);
        CHECK_SMALL("Phi Phibar = I", rdiff(t, I_m, mc * mc), TOL);
        free(t);
        t = mul(p.Phi, mc, n, 0, c->Theta, n, n, 0);
        CHECK_SMALL("Phi Theta = 0", maxabs(t, mc * n), TOL);
        free(t);
        t = mul(c->Theta, n, n, 0, c->Theta, n, n, 0);
        CHECK_SMALL("Theta^2 = Theta", rdiff(t, c->Theta, n * n), TOL);
        free(t);
        t = mul(c->Theta, n, n, 0, c->Phibar, n, mc, 0);
        CHECK_SMALL("Theta Phibar = 0", maxabs(t, n * mc), TOL);
        free(t);
        double *TM = mul(c->Theta, n, n, 0, Mi, n, n, 0);
        double *MT = mul(Mi, n, n, 0, c->Theta, n, n, 1);
        CHECK_SMALL("Theta M^-1 = M^-1 Theta^T", rdiff(TM, MT, n * n), TOL);
        double *MTM = mul(MT, n, n, 0, p.M, n, n, 0);
        CHECK_SMALL("M^-1 Theta^T M = Theta", rdiff(MTM, c->Theta, n * n), TOL);
        t = mul(c->Theta, n, n, 1, p.Phi, mc, n, 1);
        CHECK_SMALL("Theta^T Phi^T = 0", maxabs(t, n * mc), TOL);
        free(t);

        /* lambda = Phibar^T (b + g - tau) - Lambda_Phi Phidot u against the KKT system, and the
         * decomposition tau + Phi^T lambda = Theta^T tau + Phi^T (alpha + rho). */
        double *tau = rnd(n, 1), *qdd = mat(n, 1), *lam = mat(mc, 1);
        kkt(n, mc, p.M, p.b, p.g, p.Phi, p.Phidot_u, tau, qdd, lam);
        double *lam2 = mat(mc, 1);
        for (int j = 0; j < mc; ++j) {
            double s = 0;
            for (int i = 0; i < n; ++i)
                s += c->Phibar[IDX(i, j, n)] * (p.b[i] + p.g[i] - tau[i]);
            for (int i = 0; i < mc; ++i)
                s -= c->Lambda_Phi[IDX(j, i, mc)] * p.Phidot_u[i];
            lam2[j] = s;
        }
        CHECK_SMALL("lambda (multiplier formula) vs KKT", rdiff(lam2, lam, mc), TOL);
        double *lhs = mat(n, 1), *rhs = mat(n, 1);
        for (int i = 0; i < n; ++i) {
            lhs[i] = tau[i];
            for (int j = 0; j < mc; ++j)
                lhs[i] += p.Phi[IDX(j, i, mc)] * lam[j];
            double s = 0;
            for (int r = 0; r < n; ++r)
                s += c->Theta[IDX(r, i, n)] * tau[r];
            for (int j = 0; j < mc; ++j)
                s += p.Phi[IDX(j, i, mc)] * (c->alpha[j] + c->rho[j]);
            rhs[i] = s;
        }
        CHECK_SMALL("tau + Phi^T lambda = Theta^T tau + Phi^T(alpha+rho)", rdiff(lhs, rhs, n), TOL);
        /* ... which equals M qdd + b + g */
        for (int i = 0; i < n; ++i) {
            double s = p.b[i] + p.g[i];
            for (int r = 0; r < n; ++r)
                s += p.M[IDX(i, r, n)] * qdd[r];
            rhs[i] = s;
        }
        CHECK_SMALL("  ... = M qdd + b + g", rdiff(lhs, rhs, n), TOL);
        free(tau);
        free(qdd);
        free(lam);
        free(lam2);
        free(lhs);
        free(rhs);
        free(PM);
        free(PMP);
        free(LP);
        free(TM);
        free(MT);
        free(MTM);
        free(Mi);
        free(I_m);
        free(I_n);
        tlbf_control_free(c);
        free_problem(&p);
    }
}

/* MATH 3 and 4: the task-space quantities, their identities and the task EOMs. */
static void test_task_space(void **state)
{
    (void)state;
    const int sizes[][3] = {{13, 6, 3}, {9, 2, 4}, {7, 0, 3}, {12, 5, 6}};
    for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; ++s) {
        int n = sizes[s][0], mc = sizes[s][1], k = sizes[s][2];
        print_message(" n=%d mc=%d k=%d\n", n, mc, k);
        problem p = make_problem(n, mc, k, 1);
        tlbf_control *c = computed(&p);
        double *Mi = inverse(p.M, n);
        double *I_k = eye(k);

        /* Lambda_c against (J Theta M^-1 Theta^T J^T)^-1 formed from the outputs */
        double *JT = mul(p.J, k, n, 0, c->Theta, n, n, 0);
        CHECK_SMALL("Jc = J Theta", rdiff(c->Jc, JT, k * n), TOL);
        double *JTM = mul(JT, k, n, 0, Mi, n, n, 0);
        double *A = mul(JTM, k, n, 0, JT, k, n, 1);
        double *Lc = inverse(A, k);
        CHECK_SMALL("Lambda_c vs (Jc M^-1 Jc^T)^-1", rdiff(c->Lambda_c, Lc, k * k), TOL);
        double *t;
        if (mc > 0) {
            t = mul(c->Jbar_c, n, k, 1, p.Phi, mc, n, 1);
            CHECK_SMALL("Jbar_c^T Phi^T = 0", maxabs(t, k * mc), TOL);
            free(t);
        }
        double *TJ = mul(c->Theta, n, n, 1, p.J, k, n, 1); /* Theta^T J^T */
        t = mul(c->Jbar_c, n, k, 1, TJ, n, k, 0);
        CHECK_SMALL("Jbar_c^T Theta^T J^T = I", rdiff(t, I_k, k * k), TOL);
        free(t);
        double *JM = mul(p.J, k, n, 0, Mi, n, n, 0);
        t = mul(JM, k, n, 0, c->NcT, n, n, 0);
        CHECK_SMALL("J M^-1 N_c^T = 0", maxabs(t, k * n), TOL);
        free(t);
        if (mc > 0) {
            double *PM = mul(p.Phi, mc, n, 0, Mi, n, n, 0);
            t = mul(PM, mc, n, 0, c->NcT, n, n, 0);
            CHECK_SMALL("Phi M^-1 N_c^T = 0", maxabs(t, mc * n), TOL);
            free(t);
            free(PM);
            t = mul(c->Phibar, n, mc, 1, c->NcT, n, n, 0);
            CHECK_SMALL("Phibar^T N_c^T = 0", maxabs(t, mc * n), TOL);
            free(t);
        }
        t = mul(c->Jbar_c, n, k, 1, c->NcT, n, n, 0);
        CHECK_SMALL("Jbar_c^T N_c^T = 0", maxabs(t, k * n), TOL);
        free(t);
        /* unconstrained: Lambda, Jbar, N */
        double *Au = mul(JM, k, n, 0, p.J, k, n, 1);
        double *Lu = inverse(Au, k);
        CHECK_SMALL("Lambda vs (J M^-1 J^T)^-1", rdiff(c->Lambda, Lu, k * k), TOL);
        t = mul(p.J, k, n, 0, c->Jbar, n, k, 0);
        CHECK_SMALL("J Jbar = I", rdiff(t, I_k, k * k), TOL);
        free(t);
        t = mul(JM, k, n, 0, c->NT, n, n, 0);
        CHECK_SMALL("J M^-1 N^T = 0", maxabs(t, k * n), TOL);
        free(t);

        /* Constrained task EOM: Lambda_c xdd + mu_c + p_c = Jbar_c^T tau for any tau (KKT),
         * and unconstrained Lambda xdd + mu + p = Jbar^T tau with qdd = M^-1 (tau - b - g). */
        double *tau = rnd(n, 1), *qdd = mat(n, 1), *lam = mat(mc, 1);
        kkt(n, mc, p.M, p.b, p.g, p.Phi, p.Phidot_u, tau, qdd, lam);
        double *xdd = mat(k, 1), *l = mat(k, 1), *r = mat(k, 1);
        for (int i = 0; i < k; ++i) {
            double s = p.Jdot_u[i];
            for (int j = 0; j < n; ++j)
                s += p.J[IDX(i, j, k)] * qdd[j];
            xdd[i] = s;
        }
        for (int i = 0; i < k; ++i) {
            double s = c->mu_c[i] + c->p_c[i], q = 0;
            for (int j = 0; j < k; ++j)
                s += c->Lambda_c[IDX(i, j, k)] * xdd[j];
            for (int j = 0; j < n; ++j)
                q += c->Jbar_c[IDX(j, i, n)] * tau[j];
            l[i] = s;
            r[i] = q;
        }
        CHECK_SMALL("Lambda_c xdd + mu_c + p_c = Jbar_c^T tau", rdiff(l, r, k), TOL);
        double *u_tau = mat(n, 1);
        for (int i = 0; i < n; ++i)
            u_tau[i] = tau[i] - p.b[i] - p.g[i];
        double *qdd_u = mul(Mi, n, n, 0, u_tau, n, 1, 0);
        for (int i = 0; i < k; ++i) {
            double s = p.Jdot_u[i];
            for (int j = 0; j < n; ++j)
                s += p.J[IDX(i, j, k)] * qdd_u[j];
            xdd[i] = s;
        }
        for (int i = 0; i < k; ++i) {
            double s = c->mu[i] + c->p[i], q = 0;
            for (int j = 0; j < k; ++j)
                s += c->Lambda[IDX(i, j, k)] * xdd[j];
            for (int j = 0; j < n; ++j)
                q += c->Jbar[IDX(j, i, n)] * tau[j];
            l[i] = s;
            r[i] = q;
        }
        CHECK_SMALL("Lambda xdd + mu + p = Jbar^T tau (no constraints)", rdiff(l, r, k), TOL);
        free(tau);
        free(qdd);
        free(lam);
        free(xdd);
        free(l);
        free(r);
        free(u_tau);
        free(qdd_u);
        free(JT);
        free(JTM);
        free(A);
        free(Lc);
        free(TJ);
        free(JM);
        free(Au);
        free(Lu);
        free(Mi);
        free(I_k);
        tlbf_control_free(c);
        free_problem(&p);
    }
}

/* Closed loop of the law through the KKT system for each passive case. */
static void run_law_case(int n, int mc, int k, int np, int with_tau0, int with_lambda_d)
{
    print_message(" n=%d mc=%d k=%d np=%d tau0=%d lambda_d=%d\n", n, mc, k, np, with_tau0,
                  with_lambda_d);
    problem p = make_problem(n, mc, k, 1);
    tlbf_control *c = computed(&p);
    tlbf_error err = {0};
    int *pidx = calloc((size_t)(np > 0 ? np : 1), sizeof(int));
    for (int i = 0; i < np; ++i)
        pidx[i] = (3 * i + 1) % n; /* distinct for these sizes */
    assert_int_equal(tlbf_control_set_passive(c, np, pidx, &err), 0);
    double *fstar = rnd(k, 1), *tau0 = with_tau0 ? rnd(n, 1) : NULL;
    double *lambda_d = with_lambda_d ? rnd(mc, 1) : NULL;
    double *tau = mat(n, 1), *lambda = mat(mc, 1);
    int rc = tlbf_control_law(c, fstar, tau0, lambda_d, tau, lambda, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);

    /* (39): tau + Phi^T lambda = Theta^T J^T Fc + Phi^T (alpha + rho) + N_c^T tau0_used */
    double *l = mat(n, 1), *r = mat(n, 1);
    for (int i = 0; i < n; ++i) {
        double s = tau[i];
        for (int j = 0; j < mc; ++j)
            s += p.Phi[IDX(j, i, mc)] * lambda[j];
        l[i] = s;
        double q = 0;
        for (int a = 0; a < n; ++a) {
            double jtf = 0;
            for (int j = 0; j < k; ++j)
                jtf += p.J[IDX(j, a, k)] * c->Fc[j];
            q += c->Theta[IDX(a, i, n)] * jtf + c->NcT[IDX(i, a, n)] * c->tau0_used[a];
        }
        for (int j = 0; j < mc; ++j)
            q += p.Phi[IDX(j, i, mc)] * (c->alpha[j] + c->rho[j]);
        r[i] = q;
    }
    CHECK_SMALL("(39) tau + Phi^T lambda = RHS", rdiff(l, r, n), TOL);
    /* (26): Jbar^T Theta^T tau = Lambda f* + mu + p - Jbar^T Phi^T (alpha + rho) */
    double *Ttau = mat(n, 1), *PT = mat(n, 1);
    cblas_dgemv(CblasColMajor, CblasTrans, n, n, 1.0, c->Theta, n, tau, 1, 0.0, Ttau, 1);
    for (int i = 0; i < n; ++i) {
        double s = 0;
        for (int j = 0; j < mc; ++j)
            s += p.Phi[IDX(j, i, mc)] * (c->alpha[j] + c->rho[j]);
        PT[i] = s;
    }
    double *l26 = mat(k, 1), *r26 = mat(k, 1);
    for (int i = 0; i < k; ++i) {
        double s = 0, q = c->mu[i] + c->p[i];
        for (int a = 0; a < n; ++a) {
            s += c->Jbar[IDX(a, i, n)] * Ttau[a];
            q -= c->Jbar[IDX(a, i, n)] * PT[a];
        }
        for (int j = 0; j < k; ++j)
            q += c->Lambda[IDX(i, j, k)] * fstar[j];
        l26[i] = s;
        r26[i] = q;
    }
    CHECK_SMALL("(26) Jbar^T Theta^T tau = Lambda f* + mu + p - ...", rdiff(l26, r26, k), TOL);

    /* forward dynamics with tau: xdd = f*, lambda as predicted, S_p tau = 0 */
    double *qdd = mat(n, 1), *lk = mat(mc, 1), *xdd = mat(k, 1);
    kkt(n, mc, p.M, p.b, p.g, p.Phi, p.Phidot_u, tau, qdd, lk);
    for (int i = 0; i < k; ++i) {
        double s = p.Jdot_u[i];
        for (int j = 0; j < n; ++j)
            s += p.J[IDX(i, j, k)] * qdd[j];
        xdd[i] = s;
    }
    CHECK_SMALL("KKT forward dynamics: xdd = f*", rdiff(xdd, fstar, k), TOL);
    if (mc) CHECK_SMALL("KKT lambda = alpha + rho - nu", rdiff(lk, lambda, mc), TOL);
    double sp = 0;
    for (int i = 0; i < np; ++i)
        sp = fmax(sp, fabs(tau[pidx[i]]));
    CHECK_SMALL("S_p tau = 0 (relative to max|tau|)", sp / fmax(1, maxabs(tau, n)), TOL);
    if (with_lambda_d && np == 0)
        CHECK_SMALL("commanded constraint force met", rdiff(lk, lambda_d, mc), TOL);
    if (with_lambda_d && np > 0 && np < mc) {
        /* the passive condition takes np of the mc multiplier directions: the rest follow
         * lambda_d; the deviation lambda - lambda_d must lie in range(B^T), B = S_p Phi^T */
        double *B = mat(np, mc), *d = mat(mc, 1);
        for (int j = 0; j < mc; ++j) {
            d[j] = lk[j] - lambda_d[j];
            for (int a = 0; a < np; ++a)
                B[IDX(a, j, np)] = p.Phi[IDX(j, pidx[a], mc)];
        }
        /* project d onto null(B): d - B^T (B B^T)^-1 B d must vanish */
        double *Bd = mul(B, np, mc, 0, d, mc, 1, 0);
        double *BBt = mul(B, np, mc, 0, B, np, mc, 1);
        int *ip = calloc((size_t)np, sizeof(int));
        assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, np, 1, BBt, np, ip, Bd, np), 0);
        double *proj = mul(B, np, mc, 1, Bd, np, 1, 0);
        for (int j = 0; j < mc; ++j)
            proj[j] = d[j] - proj[j];
        CHECK_SMALL("lambda_d met in the free multiplier directions",
                    maxabs(proj, mc) / fmax(1, maxabs(lk, mc)), TOL);
        free(B);
        free(d);
        free(Bd);
        free(BBt);
        free(ip);
        free(proj);
    }
    free(qdd);
    free(lk);
    free(xdd);
    free(Ttau);
    free(PT);
    free(l26);
    free(r26);
    free(l);
    free(r);
    free(fstar);
    free(tau0);
    free(lambda_d);
    free(tau);
    free(lambda);
    free(pidx);
    tlbf_control_free(c);
    free_problem(&p);
}

static void test_law_square(void **state)
{
    (void)state;
    run_law_case(13, 6, 3, 6, 0, 0);
    run_law_case(13, 6, 3, 6, 1, 0);
}
static void test_law_fewer_passive(void **state)
{
    (void)state;
    run_law_case(10, 4, 3, 2, 1, 0);
    run_law_case(10, 4, 3, 2, 0, 1);
}
static void test_law_more_passive(void **state)
{
    (void)state;
    run_law_case(10, 3, 2, 5, 0, 0);
    run_law_case(10, 0, 3, 4, 1, 0);
}
static void test_law_constraint_force(void **state)
{
    (void)state;
    run_law_case(9, 4, 3, 0, 1, 1);
    run_law_case(9, 4, 3, 0, 0, 0);
}

/* MATH 5.3 alternative: reduced coordinates q = E q_ind with the actuated
 * coordinates independent (Phidot = 0, as for the shoulder's linear
 * constraints). The full law's actuated torques must equal the reduced
 * operational-space torques tau_r = J_r^T (Lambda_r f* + mu_r + p_r) + N_r^T E^T tau0. */
static void test_reduced_coordinates(void **state)
{
    (void)state;
    for (int trial = 0; trial < 3; ++trial) {
        const int n = 13, mc = 6, k = 3, np = 6, na = n - np;
        problem p = make_problem(n, mc, k, 0);
        int pidx[6] = {0, 1, 2, 3, 4, 7}; /* q1..q5, q8 as in the shoulder */
        int aidx[7], ia = 0;
        for (int i = 0; i < n; ++i) {
            int passive = 0;
            for (int a = 0; a < np; ++a)
                passive |= pidx[a] == i;
            if (!passive) aidx[ia++] = i;
        }
        tlbf_control *c = computed(&p);
        tlbf_error err = {0};
        assert_int_equal(tlbf_control_set_passive(c, np, pidx, &err), 0);
        double *fstar = rnd(k, 1), *tau0 = rnd(n, 1), *tau = mat(n, 1);
        assert_int_equal(tlbf_control_law(c, fstar, tau0, NULL, tau, NULL, &err), 0);

        /* E (n x na): active rows identity, passive rows -Phi_P^-1 Phi_a */
        double *PhiP = mat(mc, np), *Phia = mat(mc, na);
        for (int a = 0; a < np; ++a)
            for (int j = 0; j < mc; ++j)
                PhiP[IDX(j, a, mc)] = p.Phi[IDX(j, pidx[a], mc)];
        for (int a = 0; a < na; ++a)
            for (int j = 0; j < mc; ++j)
                Phia[IDX(j, a, mc)] = p.Phi[IDX(j, aidx[a], mc)];
        int ip[6];
        assert_int_equal(LAPACKE_dgesv(LAPACK_COL_MAJOR, mc, na, PhiP, mc, ip, Phia, mc), 0);
        double *E = mat(n, na);
        for (int a = 0; a < na; ++a) {
            E[IDX(aidx[a], a, n)] = 1.0;
            for (int r = 0; r < np; ++r)
                E[IDX(pidx[r], a, n)] = -Phia[IDX(r, a, mc)];
        }
        double *PE = mul(p.Phi, mc, n, 0, E, n, na, 0);
        CHECK_SMALL("Phi E = 0", maxabs(PE, mc * na), TOL);
        /* reduced model */
        double *ME = mul(p.M, n, n, 0, E, n, na, 0);
        double *Mr = mul(E, n, na, 1, ME, n, na, 0);
        double *br = mul(E, n, na, 1, p.b, n, 1, 0);
        double *gr = mul(E, n, na, 1, p.g, n, 1, 0);
        double *Jr = mul(p.J, k, n, 0, E, n, na, 0);
        double *Mri = inverse(Mr, na);
        double *JM = mul(Jr, k, na, 0, Mri, na, na, 0);
        double *A = mul(JM, k, na, 0, Jr, k, na, 1);
        double *Lr = inverse(A, k);
        double *Jbr = mul(JM, k, na, 1, Lr, k, k, 0); /* Mr^-1 Jr^T Lr (na x k) */
        CHECK_SMALL("Lambda_c = Lambda_r (reduced)", rdiff(c->Lambda_c, Lr, k * k), 1e-9);
        double *F = mat(k, 1);
        for (int i = 0; i < k; ++i) {
            double s = 0; /* Jbar_r^T (b_r + g_r); the Jdot u term below */
            for (int j = 0; j < na; ++j)
                s += Jbr[IDX(j, i, na)] * (br[j] + gr[j]);
            F[i] = s;
        }
        for (int i = 0; i < k; ++i) {
            double s = 0;
            for (int j = 0; j < k; ++j)
                s += Lr[IDX(i, j, k)] * (fstar[j] - p.Jdot_u[j]);
            F[i] += s;
        }
        double *taur = mul(Jr, k, na, 1, F, k, 1, 0);
        double *tau0r = mul(E, n, na, 1, tau0, n, 1, 0);
        /* N_r^T tau0r = tau0r - Jr^T Jbr^T tau0r */
        double *jt = mul(Jbr, na, k, 1, tau0r, na, 1, 0);
        double *jjt = mul(Jr, k, na, 1, jt, k, 1, 0);
        for (int i = 0; i < na; ++i)
            taur[i] += tau0r[i] - jjt[i];
        double *ta = mat(na, 1);
        for (int a = 0; a < na; ++a)
            ta[a] = tau[aidx[a]];
        CHECK_SMALL("actuated tau = reduced tau_r", rdiff(ta, taur, na), 1e-9);
        double *Et = mul(E, n, na, 1, tau, n, 1, 0);
        CHECK_SMALL("E^T tau = tau_r", rdiff(Et, taur, na), 1e-9);
        free(PhiP);
        free(Phia);
        free(E);
        free(PE);
        free(ME);
        free(Mr);
        free(br);
        free(gr);
        free(Jr);
        free(Mri);
        free(JM);
        free(A);
        free(Lr);
        free(Jbr);
        free(F);
        free(taur);
        free(tau0r);
        free(jt);
        free(jjt);
        free(ta);
        free(Et);
        free(fstar);
        free(tau0);
        free(tau);
        tlbf_control_free(c);
        free_problem(&p);
    }
}

/* The shoulder's structure (MATH 5.1-5.3): S_p Phi^T = I_6, tau = (I - Phi^T S_p) Gamma_par,
 * tau9 = Gamma_par_9 while tau6, tau7 pick up the girdle's share. */
static void test_shoulder_structure(void **state)
{
    (void)state;
    const int n = 13, mc = 6, k = 3;
    const double c_[5] = {-0.242001, 0.1025, -0.049, 0.396002, 0.178};
    problem p = make_problem(n, mc, k, 0);
    memset(p.Phi, 0, sizeof(double) * mc * n);
    for (int i = 0; i < 5; ++i) {
        p.Phi[IDX(i, i, mc)] = 1.0;
        p.Phi[IDX(i, 6, mc)] = -c_[i]; /* q7 is index 6 */
    }
    p.Phi[IDX(5, 7, mc)] = 1.0; /* q8 + q6 = 0 */
    p.Phi[IDX(5, 5, mc)] = 1.0;
    memset(p.J, 0, sizeof(double) * k * n);
    p.J[IDX(0, 5, k)] = p.J[IDX(1, 6, k)] = p.J[IDX(2, 8, k)] = 1.0;
    memset(p.Jdot_u, 0, sizeof(double) * k);
    tlbf_control *c = computed(&p);
    tlbf_error err = {0};
    int pidx[6] = {0, 1, 2, 3, 4, 7};
    assert_int_equal(tlbf_control_set_passive(c, 6, pidx, &err), 0);
    double fstar[3] = {0.3, -1.2, 0.7};
    assert_int_equal(tlbf_control_law(c, fstar, NULL, NULL, NULL, NULL, &err), 0);
    const double *G = c->Gamma_par, *tau = c->tau;
    double t7 = G[6];
    for (int i = 0; i < 5; ++i)
        t7 += c_[i] * G[i]; /* tau7 = G7 + sum c_i G_i */
    double want[3] = {G[5] - G[7], t7, G[8]};
    double got[3] = {tau[5], tau[6], tau[8]};
    CHECK_SMALL("tau6 = G6 - G8, tau7 = G7 + sum c_i G_i, tau9 = G9", rdiff(got, want, 3), TOL);
    CHECK_SMALL("lambda = alpha + rho + S_p Gamma_par",
                fabs(c->lambda[5] - (c->alpha[5] + c->rho[5] + G[7])), TOL);
    tlbf_control_free(c);
    free_problem(&p);
}

/* Rank deficiency is detected and reported as TLBF_ERANK. */
static void test_rank_deficiency(void **state)
{
    (void)state;
    tlbf_error err = {0};
    const int n = 8, mc = 3, k = 2;
    /* J Theta rank-deficient: a task row inside the row space of Phi (J = Phi row 0 and a
     * random row): on the constraint manifold that row cannot move. */
    problem p = make_problem(n, mc, k, 1);
    for (int j = 0; j < n; ++j)
        p.J[IDX(0, j, k)] = p.Phi[IDX(0, j, mc)];
    tlbf_control *c = NULL;
    assert_int_equal(tlbf_control_alloc(n, mc, k, &c, &err), 0);
    assert_int_equal(tlbf_control_compute(c, p.M, p.b, p.g, p.Phi, p.Phidot_u, p.J, p.Jdot_u, &err),
                     TLBF_ERANK);
    print_message("  message: %s\n", err.message);
    assert_non_null(strstr(err.message, "J Theta"));
    /* Phi rank-deficient: a duplicated constraint row */
    problem q = make_problem(n, mc, k, 1);
    for (int j = 0; j < n; ++j)
        q.Phi[IDX(2, j, mc)] = 2.0 * q.Phi[IDX(1, j, mc)];
    assert_int_equal(tlbf_control_compute(c, q.M, q.b, q.g, q.Phi, q.Phidot_u, q.J, q.Jdot_u, &err),
                     TLBF_ERANK);
    assert_non_null(strstr(err.message, "Phi"));
    /* J itself rank-deficient (two equal rows) */
    problem r = make_problem(n, mc, k, 1);
    for (int j = 0; j < n; ++j)
        r.J[IDX(1, j, k)] = r.J[IDX(0, j, k)];
    assert_int_equal(tlbf_control_compute(c, r.M, r.b, r.g, r.Phi, r.Phidot_u, r.J, r.Jdot_u, &err),
                     TLBF_ERANK);
    /* non-SPD M */
    problem s = make_problem(n, mc, k, 1);
    s.M[0] = -5;
    assert_int_equal(tlbf_control_compute(c, s.M, s.b, s.g, s.Phi, s.Phidot_u, s.J, s.Jdot_u, &err),
                     TLBF_ENUMERIC);
    /* NaN input */
    s.M[0] = NAN;
    assert_int_equal(tlbf_control_compute(c, s.M, s.b, s.g, s.Phi, s.Phidot_u, s.J, s.Jdot_u, &err),
                     TLBF_ENUMERIC);
    /* the same workspace still works afterwards */
    problem t = make_problem(n, mc, k, 1);
    assert_int_equal(tlbf_control_compute(c, t.M, t.b, t.g, t.Phi, t.Phidot_u, t.J, t.Jdot_u, &err),
                     0);
    /* singular S_p Phi^T: passive coordinates on which Phi has two proportional columns */
    int pidx[3] = {0, 1, 2};
    for (int j = 0; j < mc; ++j)
        t.Phi[IDX(j, 1, mc)] = 3.0 * t.Phi[IDX(j, 0, mc)];
    assert_int_equal(tlbf_control_compute(c, t.M, t.b, t.g, t.Phi, t.Phidot_u, t.J, t.Jdot_u, &err),
                     0);
    assert_int_equal(tlbf_control_set_passive(c, 3, pidx, &err), 0);
    double fstar[2] = {1, 2};
    assert_int_equal(tlbf_control_law(c, fstar, NULL, NULL, NULL, NULL, &err), TLBF_ERANK);
    print_message("  message: %s\n", err.message);
    /* bad sizes and passive sets */
    tlbf_control *bad = NULL;
    assert_int_equal(tlbf_control_alloc(3, 3, 1, &bad, &err), TLBF_EINVAL);
    int dup[2] = {1, 1};
    assert_int_equal(tlbf_control_set_passive(c, 2, dup, &err), TLBF_EINVAL);
    int out[1] = {n};
    assert_int_equal(tlbf_control_set_passive(c, 1, out, &err), TLBF_EINVAL);
    tlbf_control_free(c);
    free_problem(&p);
    free_problem(&q);
    free_problem(&r);
    free_problem(&s);
    free_problem(&t);
}

/* Two masses m1, m2 on coordinates held equal by the constraint q1 - q2 = 0,
 * the task x = q1, no velocity terms, generalized gravity g: by hand, the
 * pair moves as one mass m1 + m2, so Lambda_Phi = m1 m2 / (m1 + m2),
 * Phibar = (m2, -m1) / (m1 + m2), Theta = [m1 m2; m1 m2] / (m1 + m2),
 * Lambda_c = m1 + m2 and Fc = (m1 + m2) f* + g1 + g2. Without passive joints
 * tau = Theta^T J^T Fc and lambda = rho = (m2 g1 - m1 g2) / (m1 + m2); with q2
 * passive, tau = (Fc, 0) and lambda = -(m2 f* + g2), from row 2 of
 * M qdd + g - Phi^T lambda = tau at qdd = (f*, f*). */
static void test_two_masses_closed_form(void **state)
{
    (void)state;
    const double m1 = 2.0, m2 = 3.0, g1 = 0.5, g2 = -1.2, a = 0.7, s = m1 + m2;
    const double M[4] = {m1, 0, 0, m2}, b[2] = {0, 0}, g[2] = {g1, g2};
    const double Phi[2] = {1, -1}, Phidot_u[1] = {0}, J[2] = {1, 0}, Jdot_u[1] = {0};
    tlbf_control *c = NULL;
    tlbf_error err;
    assert_int_equal(tlbf_control_alloc(2, 1, 1, &c, &err), 0);
    assert_int_equal(tlbf_control_compute(c, M, b, g, Phi, Phidot_u, J, Jdot_u, &err), 0);
    assert_near(c->Lambda_Phi[0], m1 * m2 / s, 1e-14);
    assert_near(c->Phibar[0], m2 / s, 1e-14);
    assert_near(c->Phibar[1], -m1 / s, 1e-14);
    const double theta[4] = {m1 / s, m1 / s, m2 / s, m2 / s}; /* column-major */
    for (int i = 0; i < 4; ++i)
        assert_near(c->Theta[i], theta[i], 1e-14);
    assert_near(c->Lambda_c[0], s, 1e-13);
    assert_near(c->rho[0], (m2 * g1 - m1 * g2) / s, 1e-14);
    assert_near(c->p_c[0], g1 + g2, 1e-14);
    const double fstar[1] = {a};
    double tau[2], lambda[1];
    assert_int_equal(tlbf_control_law(c, fstar, NULL, NULL, tau, lambda, &err), 0);
    const double Fc = s * a + g1 + g2;
    assert_near(c->Fc[0], Fc, 1e-13);
    assert_near(tau[0], m1 / s * Fc, 1e-13);
    assert_near(tau[1], m2 / s * Fc, 1e-13);
    assert_near(lambda[0], (m2 * g1 - m1 * g2) / s, 1e-13);
    /* row 1 of the equations of motion at qdd = (a, a) holds */
    assert_near(m1 * a + g1 - Phi[0] * lambda[0], tau[0], 1e-13);
    const int passive[1] = {1};
    assert_int_equal(tlbf_control_set_passive(c, 1, passive, &err), 0);
    assert_int_equal(tlbf_control_law(c, fstar, NULL, NULL, tau, lambda, &err), 0);
    assert_near(tau[0], Fc, 1e-13);
    assert_near(tau[1], 0.0, 1e-14);
    assert_near(lambda[0], -(m2 * a + g2), 1e-13);
    tlbf_control_free(c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_constraint_space),    cmocka_unit_test(test_task_space),
        cmocka_unit_test(test_law_square),          cmocka_unit_test(test_law_fewer_passive),
        cmocka_unit_test(test_law_more_passive),    cmocka_unit_test(test_law_constraint_force),
        cmocka_unit_test(test_reduced_coordinates), cmocka_unit_test(test_shoulder_structure),
        cmocka_unit_test(test_rank_deficiency),     cmocka_unit_test(test_two_masses_closed_form),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
