/* qp_active_set.c - the reference QP solver: the dual active-set method of
 * Goldfarb & Idnani (Math. Programming 27, 1983), in the numerically stable
 * form of Powell's and Gaspero's QuadProg++ (J = L^{-T} Q kept orthogonal-
 * updated by Givens rotations, R upper triangular).
 *
 * Written by hand because Debian 12 packages no dense active-set QP library
 * for C (quadprog is R/Python only, qpOASES and OSQP are not packaged); the
 * factorizations use LAPACK's Cholesky (done once per solve in qp_dispatch.c).
 * It needs no feasible start, detects infeasibility (a step of infinite
 * length in the dual), and is exact to rounding on these small dense QPs. */
#include "qp_internal.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

struct qp_gi {
    int n, m;      /* capacities: variables, m_ineq + 2 n */
    double *J, *R; /* n x n */
    double *d, *z, *r, *np, *x_old, *u, *u_old, *s;
    int *A, *A_old, *iai, *iaexcl;
};

qp_gi *qp_gi_alloc(int n, int mi, int me, tlbf_error *err)
{
    (void)me;
    qp_gi *g = qp_calloc(1, sizeof *g, err);
    if (!g) return NULL;
    g->n = n;
    g->m = mi + 2 * n;
    size_t nn = (size_t)n * n, v = (size_t)n + 2;
    qp_allocs a = {err, 0};
    g->J = qp_take(&a, nn, sizeof(double));
    g->R = qp_take(&a, nn, sizeof(double));
    g->d = qp_take(&a, v, sizeof(double));
    g->z = qp_take(&a, v, sizeof(double));
    g->r = qp_take(&a, v, sizeof(double));
    g->np = qp_take(&a, v, sizeof(double));
    g->x_old = qp_take(&a, v, sizeof(double));
    g->u = qp_take(&a, v, sizeof(double));
    g->u_old = qp_take(&a, v, sizeof(double));
    g->s = qp_take(&a, (size_t)g->m, sizeof(double));
    g->A = qp_take(&a, v, sizeof(int));
    g->A_old = qp_take(&a, v, sizeof(int));
    g->iai = qp_take(&a, (size_t)g->m, sizeof(int));
    g->iaexcl = qp_take(&a, (size_t)g->m, sizeof(int));
    if (a.failed) {
        qp_gi_free(g);
        return NULL;
    }
    return g;
}

void qp_gi_free(qp_gi *g)
{
    if (!g) return;
    free(g->J);
    free(g->R);
    free(g->d);
    free(g->z);
    free(g->r);
    free(g->np);
    free(g->x_old);
    free(g->u);
    free(g->u_old);
    free(g->s);
    free(g->A);
    free(g->A_old);
    free(g->iai);
    free(g->iaexcl);
    free(g);
}

#define GI_EPS 2.220446049250313e-16
/* A constraint violated by at most this much (relative to 1 + |h_i|) that
 * cannot be added (its normal depends on the active ones, so the dual step
 * is unbounded) is held already up to rounding: a fixed variable whose bound
 * a row of A also holds gives such a pair. It is set aside, not reported as
 * infeasible; the certificate checks the answer on the whole problem. */
#define GI_ROUNDING_VIOLATION 1e-10
#define JM(k, j) g->J[(k) + (size_t)(j)*n]
#define RM(i, j) g->R[(i) + (size_t)(j)*n]

/* d = J^T np */
static void compute_d(qp_gi *g, int n)
{
    for (int i = 0; i < n; ++i) {
        double s = 0.0;
        const double *col = g->J + (size_t)i * n;
        for (int k = 0; k < n; ++k)
            s += col[k] * g->np[k];
        g->d[i] = s;
    }
}

/* z = J2 d2 (columns iq..n of J) */
static void update_z(qp_gi *g, int n, int iq)
{
    memset(g->z, 0, sizeof(double) * (size_t)n);
    for (int j = iq; j < n; ++j) {
        double dj = g->d[j];
        if (dj == 0.0) continue;
        const double *col = g->J + (size_t)j * n;
        for (int i = 0; i < n; ++i)
            g->z[i] += col[i] * dj;
    }
}

/* r = R^{-1} d1 */
static void update_r(qp_gi *g, int n, int iq)
{
    for (int i = iq - 1; i >= 0; --i) {
        double s = 0.0;
        for (int j = i + 1; j < iq; ++j)
            s += RM(i, j) * g->r[j];
        g->r[i] = (g->d[i] - s) / RM(i, i);
    }
}

static int add_constraint(qp_gi *g, int n, int *iq, double *R_norm)
{
    for (int j = n - 1; j >= *iq + 1; --j) {
        double cc = g->d[j - 1], ss = g->d[j], h = hypot(cc, ss);
        if (h == 0.0) continue;
        g->d[j] = 0.0;
        ss /= h;
        cc /= h;
        if (cc < 0.0) {
            cc = -cc;
            ss = -ss;
            g->d[j - 1] = -h;
        } else
            g->d[j - 1] = h;
        double xny = ss / (1.0 + cc);
        double *c0 = g->J + (size_t)(j - 1) * n, *c1 = g->J + (size_t)j * n;
        for (int k = 0; k < n; ++k) {
            double t1 = c0[k], t2 = c1[k];
            c0[k] = t1 * cc + t2 * ss;
            c1[k] = xny * (t1 + c0[k]) - t2;
        }
    }
    ++*iq;
    for (int i = 0; i < *iq; ++i)
        RM(i, *iq - 1) = g->d[i];
    if (fabs(g->d[*iq - 1]) <= 1e-14 * *R_norm) return 0; /* linearly dependent on the active set */
    *R_norm = fmax(*R_norm, fabs(g->d[*iq - 1]));
    return 1;
}

static void delete_constraint(qp_gi *g, int n, int p, int *iq, int l)
{
    int qq = -1;
    for (int i = p; i < *iq; ++i)
        if (g->A[i] == l) {
            qq = i;
            break;
        }
    if (qq < 0) return;
    for (int i = qq; i < *iq - 1; ++i) {
        g->A[i] = g->A[i + 1];
        g->u[i] = g->u[i + 1];
        for (int j = 0; j < n; ++j)
            RM(j, i) = RM(j, i + 1);
    }
    g->A[*iq - 1] = g->A[*iq];
    g->u[*iq - 1] = g->u[*iq];
    g->A[*iq] = 0;
    g->u[*iq] = 0.0;
    for (int j = 0; j < *iq; ++j)
        RM(j, *iq - 1) = 0.0;
    --*iq;
    if (*iq == 0) return;
    for (int j = qq; j < *iq; ++j) {
        double cc = RM(j, j), ss = RM(j + 1, j), h = hypot(cc, ss);
        if (h == 0.0) continue;
        cc /= h;
        ss /= h;
        RM(j + 1, j) = 0.0;
        if (cc < 0.0) {
            RM(j, j) = -h;
            cc = -cc;
            ss = -ss;
        } else
            RM(j, j) = h;
        double xny = ss / (1.0 + cc);
        for (int k = j + 1; k < *iq; ++k) {
            double t1 = RM(j, k), t2 = RM(j + 1, k);
            RM(j, k) = t1 * cc + t2 * ss;
            RM(j + 1, k) = xny * (t1 + RM(j, k)) - t2;
        }
        double *c0 = g->J + (size_t)j * n, *c1 = g->J + (size_t)(j + 1) * n;
        for (int k = 0; k < n; ++k) {
            double t1 = c0[k], t2 = c1[k];
            c0[k] = t1 * cc + t2 * ss;
            c1[k] = xny * (c0[k] + t1) - t2;
        }
    }
}

static double dotn(const double *a, const double *b, int n)
{
    double s = 0.0;
    for (int i = 0; i < n; ++i)
        s += a[i] * b[i];
    return s;
}

/* normal of constraint i (ineq index >= 0, equality -k-1) into g->np */
static void load_normal(qp_gi *g, const tlbf_qp_problem *p, int i)
{
    const int n = p->n;
    if (i < 0) {
        int k = -1 - i;
        for (int j = 0; j < n; ++j)
            g->np[j] = p->Aeq[k + (size_t)j * p->ldaeq];
    } else {
        memset(g->np, 0, sizeof(double) * (size_t)n);
        qp_con_axpy(p, i, 1.0, g->np);
    }
}

/* J = L^{-T} (H = L L^T, factored by the caller), x = -H^{-1} f; returns the
 * product c1 c2 of QuadProg++'s termination test (trace H times trace J) */
static double gi_start(qp_gi *g, const double *Lh, const tlbf_qp_problem *p, double *x)
{
    const int n = p->n;
    double c1 = 0.0, c2 = 0.0;
    memset(g->J, 0, sizeof(double) * (size_t)n * n);
    memset(g->R, 0, sizeof(double) * (size_t)n * n);
    for (int j = 0; j < n; ++j)
        JM(j, j) = 1.0;
    for (int j = 0; j < n; ++j)
        x[j] = p->f ? -p->f[j] : 0.0;
    if (!p->H) return (double)n * n;
    for (int j = 0; j < n; ++j)
        c1 += p->H[j + (size_t)j * p->ldh];
    /* solve L^T J = I: J upper triangular */
    LAPACKE_dtrtrs_work(LAPACK_COL_MAJOR, 'L', 'T', 'N', n, n, Lh, n, g->J, n);
    for (int j = 0; j < n; ++j)
        c2 += JM(j, j);
    LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', n, 1, Lh, n, x, n);
    return c1 * c2;
}

/* Hold every equality. A row dependent on those already held is dropped when
 * consistent (multiplier 0), else the problem is infeasible. With iq == n the
 * held rows span R^n, so the row is dependent without a rotation (which
 * would write past R). */
static int gi_equalities(qp_gi *g, const tlbf_qp_problem *p, double *x, double feas_tol, int *iq,
                         double *R_norm, tlbf_error *err)
{
    const int n = p->n;
    for (int k = 0; k < p->m_eq; ++k) {
        load_normal(g, p, -1 - k);
        if (*iq < n) {
            compute_d(g, n);
            update_z(g, n, *iq);
            update_r(g, n, *iq);
            double zz = dotn(g->z, g->z, n), znp = dotn(g->z, g->np, n);
            double t2 = 0.0;
            double res = p->beq[k] - dotn(g->np, x, n);
            if (fabs(zz) > GI_EPS && fabs(znp) > 0) t2 = res / znp;
            for (int j = 0; j < n; ++j)
                x[j] += t2 * g->z[j];
            g->u[*iq] = t2;
            for (int j = 0; j < *iq; ++j)
                g->u[j] -= t2 * g->r[j];
            g->A[*iq] = -1 - k;
            if (add_constraint(g, n, iq, R_norm)) continue;
            /* dependent: undo (u of the held rows changed by t2 r, t2 ~ 0 here) */
            --*iq;
            for (int j = 0; j <= *iq; ++j)
                RM(j, *iq) = 0.0;
            g->u[*iq] = 0.0;
        }
        double r2 = p->beq[k] - dotn(g->np, x, n);
        if (fabs(r2) > feas_tol * fmax(1.0, fabs(p->beq[k]))) {
            tlbf_error_set(err, TLBF_EINFEASIBLE,
                           "equality row %d is a combination of the rows before it but "
                           "misses their value by %.3g",
                           k, r2);
            return TLBF_QP_INFEASIBLE;
        }
    }
    return TLBF_QP_OPTIMAL;
}

/* one constraint violated by x: the most violated one not excluded; -1 if none */
static int gi_pick(const qp_gi *g, int m)
{
    double ss = 0.0;
    int ip = -1;
    for (int i = 0; i < m; ++i) {
        double si = g->s[i];
        if (si < ss && g->iai[i] != -1 && g->iaexcl[i]) {
            ss = si;
            ip = i;
        }
    }
    return ip;
}

/* the inequalities: Goldfarb-Idnani's steps 1-3 (QuadProg++'s labels l2, l2a) */
static int gi_inequalities(qp_gi *g, const tlbf_qp_problem *p, double *x, double c1c2, int maxit,
                           int *iq, double *R_norm, int *iters, tlbf_error *err)
{
    const int n = p->n, m = qp_mall(p), pe = *iq;
    for (int i = 0; i < m; ++i)
        g->iai[i] = i;
    for (;;) {
        /* step 1: choose a violated constraint */
        if (++*iters > maxit) return TLBF_QP_MAXITER;
        for (int i = pe; i < *iq; ++i)
            g->iai[g->A[i]] = -1;
        double psi = 0.0;
        for (int i = 0; i < m; ++i) {
            g->iaexcl[i] = 1;
            if (!qp_con_exists(p, i)) {
                g->s[i] = 0.0;
                g->iai[i] = -1;
                continue;
            }
            double sum = qp_con_dot(p, i, x) - qp_con_h(p, i);
            g->s[i] = sum;
            psi += fmin(0.0, sum);
        }
        /* QuadProg++'s test, capped: with H = I and n = 100 it would accept
         * violations of 4e-8 */
        if (fabs(psi) <= fmin(m * GI_EPS * c1c2 * 100.0, 1e-11)) return TLBF_QP_OPTIMAL;
        for (int i = 0; i < *iq; ++i) {
            g->u_old[i] = g->u[i];
            g->A_old[i] = g->A[i];
        }
        memcpy(g->x_old, x, sizeof(double) * (size_t)n);
    l2:;
        int ip = gi_pick(g, m);
        if (ip < 0) return TLBF_QP_OPTIMAL;
        load_normal(g, p, ip);
        g->u[*iq] = 0.0;
        g->A[*iq] = ip;
    l2a:
        if (++*iters > maxit) return TLBF_QP_MAXITER;
        compute_d(g, n);
        update_z(g, n, *iq);
        update_r(g, n, *iq);
        /* step length: t1 in the dual, t2 in the primal */
        int l = 0;
        double t1 = INFINITY, t2;
        for (int k = pe; k < *iq; ++k)
            if (g->r[k] > 0.0 && g->u[k] / g->r[k] < t1) {
                t1 = g->u[k] / g->r[k];
                l = g->A[k];
            }
        double zz = dotn(g->z, g->z, n), znp = dotn(g->z, g->np, n);
        t2 = fabs(zz) > GI_EPS ? -g->s[ip] / znp : INFINITY;
        double t = fmin(t1, t2);
        if (!(t < INFINITY) && -g->s[ip] <= GI_ROUNDING_VIOLATION * (1.0 + fabs(qp_con_h(p, ip)))) {
            g->iaexcl[ip] = 0;
            goto l2;
        }
        if (!(t < INFINITY)) {
            char what[64];
            qp_con_describe(p, ip, what, sizeof what);
            tlbf_error_set(err, TLBF_EINFEASIBLE,
                           "the %s (violated by %.3g) cannot be met together with the "
                           "constraints held (unbounded dual step)",
                           what, -g->s[ip]);
            return TLBF_QP_INFEASIBLE;
        }
        if (!(t2 < INFINITY)) {
            /* dual step only */
            for (int k = 0; k < *iq; ++k)
                g->u[k] -= t * g->r[k];
            g->u[*iq] += t;
            g->iai[l] = l;
            delete_constraint(g, n, pe, iq, l);
            goto l2a;
        }
        for (int j = 0; j < n; ++j)
            x[j] += t * g->z[j];
        for (int k = 0; k < *iq; ++k)
            g->u[k] -= t * g->r[k];
        g->u[*iq] += t;
        if (fabs(t - t2) < GI_EPS * fmax(1.0, fabs(t2))) {
            /* full step: add constraint ip */
            if (!add_constraint(g, n, iq, R_norm)) {
                g->iaexcl[ip] = 0;
                delete_constraint(g, n, pe, iq, ip);
                for (int i = 0; i < m; ++i)
                    g->iai[i] = qp_con_exists(p, i) ? i : -1;
                for (int i = pe; i < *iq; ++i) {
                    g->A[i] = g->A_old[i];
                    g->u[i] = g->u_old[i];
                    g->iai[g->A[i]] = -1;
                }
                memcpy(x, g->x_old, sizeof(double) * (size_t)n);
                goto l2;
            }
            g->iai[ip] = -1;
            continue;
        }
        /* partial step: drop constraint l */
        g->iai[l] = l;
        delete_constraint(g, n, pe, iq, l);
        g->s[ip] = qp_con_dot(p, ip, x) - qp_con_h(p, ip);
        goto l2a;
    }
}

int qp_gi_solve(qp_gi *g, const double *Lh, const tlbf_qp_options *opt, const tlbf_qp_problem *p,
                tlbf_qp_solution *sol, tlbf_error *err)
{
    const int n = p->n, me = p->m_eq, m = qp_mall(p);
    double *x = sol->x;
    const int maxit = opt->max_iter > 0 ? opt->max_iter : 20 * (m + me + n) + 100;
    int iters = 0, iq = 0;
    double R_norm = 1.0;
    double c1c2 = gi_start(g, Lh, p, x);
    int status = gi_equalities(g, p, x, opt->feas_tol, &iq, &R_norm, err);
    if (status == TLBF_QP_OPTIMAL)
        status = gi_inequalities(g, p, x, c1c2, maxit, &iq, &R_norm, &iters, err);
    if (status == TLBF_QP_MAXITER)
        tlbf_error_set(err, TLBF_EMAXITER, "no optimum after %d iterations", maxit);
    sol->iterations = iters;
    /* only the active constraints get a multiplier: the rest are zero, not what
     * sol held (the sphere's fallback hands over a failed polish's
     * multipliers, which once failed stationarity by 0.04, docs/fuzzing.md) */
    qp_clear_multipliers(sol);
    memset(sol->working_set, 0, sizeof(int) * (size_t)m);
    for (int k = 0; k < iq; ++k) {
        int a = g->A[k];
        if (a < 0)
            sol->lambda_eq[-1 - a] = -g->u[k];
        else {
            *qp_con_mult(sol, p, a) = g->u[k];
            sol->working_set[a] = 1;
        }
    }
    sol->status = (tlbf_qp_status)status;
    if (status == TLBF_QP_OPTIMAL && !tlbf_all_finite(x, (size_t)n)) {
        sol->status = TLBF_QP_NUMERICAL;
        tlbf_error_set(err, TLBF_ENUMERIC, "the iterate is not finite (H badly conditioned?)");
    }
    return 0;
}
