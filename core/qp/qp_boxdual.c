/* qp_boxdual.c - the effort QP's structure (H identity or diagonal, only box
 * bounds and a few equalities) solved exactly through its m_eq-dimensional
 * dual: for multipliers nu of Aeq x = beq the minimizer over the box is
 *     x_j(nu) = clip((-f_j - (Aeq^T nu)_j) / h_j, lb_j, ub_j),
 * the dual function theta(nu) = L(x(nu), nu) is concave and piecewise
 * quadratic with gradient F(nu) = Aeq x(nu) - beq, and F = 0 is solved by a
 * semismooth Newton method (generalized Hessian -Aeq_F D_F^-1 Aeq_F^T over the
 * free variables F) with an Armijo line search on theta. Each iteration is
 * O(n m_eq^2) and an m_eq x m_eq Cholesky; no n x n matrix is formed. Once the
 * free set is the optimal one, F is affine and one full step is exact.
 * Used as the sphere method's polish for this structure (docs/qp.md), started
 * from the least-squares multipliers at the sphere point. Written by hand: no
 * packaged library solves this dual. */
#include "qp_internal.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

int qp_boxdual_alloc(qp_boxdual *d, int n, int me, tlbf_error *err)
{
    memset(d, 0, sizeof *d);
    d->n = n;
    d->me = me;
    size_t m1 = (size_t)me + 1;
    qp_allocs a = {err, 0};
    d->nu = qp_take(&a, m1, sizeof(double));
    d->nt = qp_take(&a, m1, sizeof(double));
    d->dnu = qp_take(&a, m1, sizeof(double));
    d->F = qp_take(&a, m1, sizeof(double));
    d->Ft = qp_take(&a, m1, sizeof(double));
    d->M = qp_take(&a, m1 * m1, sizeof(double));
    d->g = qp_take(&a, (size_t)n + 1, sizeof(double));
    d->x = qp_take(&a, (size_t)n + 1, sizeof(double));
    d->xt = qp_take(&a, (size_t)n + 1, sizeof(double));
    if (a.failed) {
        qp_boxdual_free(d);
        return TLBF_ENOMEM;
    }
    return 0;
}

void qp_boxdual_free(qp_boxdual *d)
{
    free(d->nu);
    free(d->nt);
    free(d->dnu);
    free(d->F);
    free(d->Ft);
    free(d->M);
    free(d->g);
    free(d->x);
    free(d->xt);
    memset(d, 0, sizeof *d);
}

static inline double hdiag_of(const double *hd, int j) { return hd ? hd[j] : 1.0; }

/* g = Aeq^T nu */
static void aeq_t(const tlbf_qp_problem *p, const double *nu, double *g)
{
    for (int j = 0; j < p->n; ++j) {
        double v = 0.0;
        const double *col = p->Aeq + (size_t)j * p->ldaeq;
        for (int k = 0; k < p->m_eq; ++k)
            v += col[k] * nu[k];
        g[j] = v;
    }
}

/* x = x(nu) into x, F = Aeq x - beq; returns theta(nu) */
static double evaluate(qp_boxdual *d, const tlbf_qp_problem *p, const double *hd,
                       const double *nu, double *x, double *F)
{
    const int n = p->n, me = p->m_eq;
    aeq_t(p, nu, d->g);
    double theta = 0.0;
    for (int k = 0; k < me; ++k) {
        F[k] = -p->beq[k];
        theta -= nu[k] * p->beq[k];
    }
    for (int j = 0; j < n; ++j) {
        double h = hdiag_of(hd, j), fj = p->f ? p->f[j] : 0.0;
        double v = (-fj - d->g[j]) / h;
        if (p->lb && v < p->lb[j])
            v = p->lb[j];
        if (p->ub && v > p->ub[j])
            v = p->ub[j];
        x[j] = v;
        theta += (0.5 * h * v + fj + d->g[j]) * v;
        const double *col = p->Aeq + (size_t)j * p->ldaeq;
        for (int k = 0; k < me; ++k)
            F[k] += col[k] * v;
    }
    return theta;
}

/* 1 if x_j is strictly between its bounds */
static inline int is_free(const tlbf_qp_problem *p, const double *x, int j)
{
    return !(p->lb && x[j] <= p->lb[j]) && !(p->ub && x[j] >= p->ub[j]);
}

/* M = Aeq_F D_F^-1 Aeq_F^T (+ a small multiple of the full one, so that M is
 * definite when few variables are free); solve M dnu = rhs in place */
static int newton_solve(qp_boxdual *d, const tlbf_qp_problem *p, const double *hd,
                        const double *x, double *rhs)
{
    const int n = p->n, me = p->m_eq;
    memset(d->M, 0, sizeof(double) * (size_t)me * me);
    double full_trace = 0.0;
    for (int j = 0; j < n; ++j) {
        const double *col = p->Aeq + (size_t)j * p->ldaeq;
        double w = 1.0 / hdiag_of(hd, j);
        for (int k = 0; k < me; ++k)
            full_trace += w * col[k] * col[k];
        if (!is_free(p, x, j))
            continue;
        for (int b = 0; b < me; ++b) {
            double cb = w * col[b];
            for (int a = b; a < me; ++a)
                d->M[a + (size_t)b * me] += col[a] * cb;
        }
    }
    double reg = 1e-12 * full_trace / (me > 0 ? me : 1);
    for (int k = 0; k < me; ++k)
        d->M[k + (size_t)k * me] += reg;
    if (LAPACKE_dpotrf_work(LAPACK_COL_MAJOR, 'L', me, d->M, me) != 0)
        return TLBF_ENUMERIC;
    LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', me, 1, d->M, me, rhs, me);
    return 0;
}

/* the least-squares multipliers at x0 over its free variables:
 * min ||(H x0 + f + Aeq^T nu)_F||, a start for the Newton iteration */
static void start_multipliers(qp_boxdual *d, const tlbf_qp_problem *p, const double *hd,
                              const double *x0)
{
    const int n = p->n, me = p->m_eq;
    memset(d->M, 0, sizeof(double) * (size_t)me * me);
    memset(d->nu, 0, sizeof(double) * (size_t)me);
    int nf = 0;
    for (int j = 0; j < n; ++j) {
        if (!is_free(p, x0, j))
            continue;
        ++nf;
        const double *col = p->Aeq + (size_t)j * p->ldaeq;
        double r = -(hdiag_of(hd, j) * x0[j] + (p->f ? p->f[j] : 0.0));
        for (int b = 0; b < me; ++b) {
            d->nu[b] += col[b] * r;
            for (int a = b; a < me; ++a)
                d->M[a + (size_t)b * me] += col[a] * col[b];
        }
    }
    if (nf < me || LAPACKE_dpotrf_work(LAPACK_COL_MAJOR, 'L', me, d->M, me) != 0) {
        memset(d->nu, 0, sizeof(double) * (size_t)me);
        return;
    }
    LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', me, 1, d->M, me, d->nu, me);
}

/* |F_k| relative to the size of row k's terms at x */
static double residual(const tlbf_qp_problem *p, const double *x, const double *F)
{
    double worst = 0.0;
    for (int k = 0; k < p->m_eq; ++k) {
        double s = fabs(p->beq[k]);
        for (int j = 0; j < p->n; ++j)
            s += fabs(p->Aeq[k + (size_t)j * p->ldaeq] * x[j]);
        if (F[k] != 0.0)
            worst = fmax(worst, s > 0 ? fabs(F[k]) / s : INFINITY);
    }
    return worst;
}

/* x, multipliers and working set of the dual point nu into s */
static void fill_solution(qp_boxdual *d, const tlbf_qp_problem *p, const double *hd,
                          tlbf_qp_solution *s)
{
    const int n = p->n, mi = p->m_ineq;
    qp_clear_multipliers(s);
    memset(s->working_set, 0, sizeof(int) * (size_t)qp_mall(p));
    memcpy(s->x, d->x, sizeof(double) * (size_t)n);
    memcpy(s->lambda_eq, d->nu, sizeof(double) * (size_t)p->m_eq);
    aeq_t(p, d->nu, d->g);
    for (int j = 0; j < n; ++j) {
        if (is_free(p, d->x, j))
            continue;
        double r = hdiag_of(hd, j) * d->x[j] + (p->f ? p->f[j] : 0.0) + d->g[j];
        int at_lo = p->lb && d->x[j] <= p->lb[j], at_up = p->ub && d->x[j] >= p->ub[j];
        if (at_lo && (!at_up || r >= 0)) {
            s->lambda_lower[j] = fmax(r, 0.0);
            s->working_set[mi + j] = 1;
        } else {
            s->lambda_upper[j] = fmax(-r, 0.0);
            s->working_set[mi + n + j] = 1;
        }
    }
}

int qp_boxdual_solve(qp_boxdual *d, const tlbf_qp_problem *p, const double *hd,
                     const double *x0, int maxit, tlbf_qp_solution *s, int *iters)
{
    const int me = p->m_eq;
    *iters = 0;
    if (p->m_ineq > 0 || me == 0)
        return TLBF_EINVAL; /* not this structure (or nothing to do: the trivial check) */
    start_multipliers(d, p, hd, x0);
    double theta = evaluate(d, p, hd, d->nu, d->x, d->F);
    for (int it = 0; it < maxit; ++it) {
        if (residual(p, d->x, d->F) <= 1e-13) {
            fill_solution(d, p, hd, s);
            return 0;
        }
        ++*iters;
        memcpy(d->dnu, d->F, sizeof(double) * (size_t)me);
        if (newton_solve(d, p, hd, d->x, d->dnu))
            return TLBF_ENUMERIC;
        double slope = 0.0;
        for (int k = 0; k < me; ++k)
            slope += d->F[k] * d->dnu[k];
        /* Armijo backtracking on the concave theta (ascent) */
        double t = 1.0, theta_t = -INFINITY;
        int accepted = 0;
        for (int ls = 0; ls < 40 && !accepted; ++ls, t *= 0.5) {
            for (int k = 0; k < me; ++k)
                d->nt[k] = d->nu[k] + t * d->dnu[k];
            theta_t = evaluate(d, p, hd, d->nt, d->xt, d->Ft);
            accepted = theta_t >= theta + 1e-4 * t * slope ||
                       residual(p, d->xt, d->Ft) <= 1e-13;
        }
        if (!accepted)
            return TLBF_ENUMERIC; /* no ascent to rounding: stalled */
        memcpy(d->nu, d->nt, sizeof(double) * (size_t)me);
        memcpy(d->x, d->xt, sizeof(double) * (size_t)p->n);
        memcpy(d->F, d->Ft, sizeof(double) * (size_t)me);
        theta = theta_t;
    }
    return TLBF_EMAXITER;
}
