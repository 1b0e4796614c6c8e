/* qp_boxdual.c - the effort QP's structure (H identity or diagonal, box bounds,
 * a few equalities and rows of A) solved exactly through its dual over the
 * row multipliers y = (nu for Aeq, mu >= 0 for A): the minimizer over the box
 *     x_j(y) = clip((-f_j - (C^T y)_j) / h_j, lb_j, ub_j),   C = [Aeq; A],
 * makes the dual function theta(y) = L(x(y), y) concave and piecewise
 * quadratic with gradient F(y) = C x(y) - [beq; b]. It is maximized by a
 * semismooth Newton method on the rows R = equalities + rows of A with mu > 0
 * or violated (a primal-dual active set for mu; generalized Hessian
 * -C_R,F D_F^-1 C_R,F^T over the free variables F), mu projected on >= 0, with
 * an Armijo line search on theta. Each iteration is O(n |R|^2) plus an |R| x |R|
 * Cholesky; no n x n matrix is formed. Once the free set and R are the optimal
 * ones, F is affine and a full step is exact. Used as the sphere method's
 * polish for this structure (docs/qp.md), started from the least-squares
 * multipliers at the sphere point; the caller falls back to the primal active
 * set when it stalls. Written by hand: no packaged library solves this dual. */
#include "qp_internal.h"

#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

int qp_boxdual_alloc(qp_boxdual *d, int n, int me, int mi, tlbf_error *err)
{
    memset(d, 0, sizeof *d);
    d->n = n;
    d->me = me;
    d->mi = mi;
    size_t m1 = (size_t)me + (size_t)mi + 1;
    qp_allocs a = {err, 0};
    d->nu = qp_take(&a, m1, sizeof(double));
    d->nt = qp_take(&a, m1, sizeof(double));
    d->dnu = qp_take(&a, m1, sizeof(double));
    d->F = qp_take(&a, m1, sizeof(double));
    d->Ft = qp_take(&a, m1, sizeof(double));
    d->rhs = qp_take(&a, m1, sizeof(double));
    d->M = qp_take(&a, m1 * m1, sizeof(double));
    d->R = qp_take(&a, m1, sizeof(int));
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
    free(d->rhs);
    free(d->M);
    free(d->R);
    free(d->g);
    free(d->x);
    free(d->xt);
    memset(d, 0, sizeof *d);
}

static inline double hdiag_of(const double *hd, int j)
{
    return hd ? hd[j] : 1.0;
}

/* entry (k, j) of C = [Aeq; A] */
static inline double c_at(const tlbf_qp_problem *p, int k, int j)
{
    return k < p->m_eq ? p->Aeq[k + (size_t)j * p->ldaeq]
                       : p->A[(k - p->m_eq) + (size_t)j * p->lda];
}

/* g = C^T y */
static void ct_y(const tlbf_qp_problem *p, const double *y, double *g)
{
    const int m = p->m_eq + p->m_ineq;
    for (int j = 0; j < p->n; ++j) {
        double v = 0.0;
        for (int k = 0; k < m; ++k)
            if (y[k] != 0.0) v += c_at(p, k, j) * y[k];
        g[j] = v;
    }
}

/* x = x(y) into x, F = C x - rhs; returns theta(y) */
static double evaluate(qp_boxdual *d, const tlbf_qp_problem *p, const double *hd, const double *y,
                       double *x, double *F)
{
    const int n = p->n, m = p->m_eq + p->m_ineq;
    ct_y(p, y, d->g);
    double theta = 0.0;
    for (int k = 0; k < m; ++k) {
        F[k] = -d->rhs[k];
        theta -= y[k] * d->rhs[k];
    }
    for (int j = 0; j < n; ++j) {
        double h = hdiag_of(hd, j), fj = p->f ? p->f[j] : 0.0;
        double v = (-fj - d->g[j]) / h;
        if (p->lb && v < p->lb[j]) v = p->lb[j];
        if (p->ub && v > p->ub[j]) v = p->ub[j];
        x[j] = v;
        theta += (0.5 * h * v + fj + d->g[j]) * v;
        for (int k = 0; k < m; ++k)
            F[k] += c_at(p, k, j) * v;
    }
    return theta;
}

/* 1 if x_j is strictly between its bounds */
static inline int is_free(const tlbf_qp_problem *p, const double *x, int j)
{
    return !(p->lb && x[j] <= p->lb[j]) && !(p->ub && x[j] >= p->ub[j]);
}

/* the rows in the Newton system: every equality, and the rows of A with mu > 0
 * or violated; returns their count */
static int newton_rows(qp_boxdual *d, const tlbf_qp_problem *p, const double *y, const double *F)
{
    int nr = 0;
    for (int k = 0; k < p->m_eq; ++k)
        d->R[nr++] = k;
    for (int k = p->m_eq; k < p->m_eq + p->m_ineq; ++k)
        if (y[k] > 0.0 || F[k] > 0.0) d->R[nr++] = k;
    return nr;
}

/* M = C_R,F D_F^-1 C_R,F^T (+ a small multiple of its full-variable version,
 * so that M is definite when few variables are free); rhs <- M^-1 rhs */
static int newton_solve(qp_boxdual *d, const tlbf_qp_problem *p, const double *hd, const double *x,
                        int nr, double *rhs)
{
    const int n = p->n;
    memset(d->M, 0, sizeof(double) * (size_t)nr * nr);
    double full_trace = 0.0;
    for (int j = 0; j < n; ++j) {
        double w = 1.0 / hdiag_of(hd, j);
        int fr = is_free(p, x, j);
        for (int b = 0; b < nr; ++b) {
            double cb = c_at(p, d->R[b], j);
            full_trace += w * cb * cb;
            if (!fr || cb == 0.0) continue;
            for (int a = b; a < nr; ++a)
                d->M[a + (size_t)b * nr] += c_at(p, d->R[a], j) * w * cb;
        }
    }
    double reg = 1e-12 * full_trace / (nr > 0 ? nr : 1);
    for (int k = 0; k < nr; ++k)
        d->M[k + (size_t)k * nr] += reg;
    if (LAPACKE_dpotrf_work(LAPACK_COL_MAJOR, 'L', nr, d->M, nr) != 0) return TLBF_ENUMERIC;
    LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', nr, 1, d->M, nr, rhs, nr);
    return 0;
}

/* the least-squares equality multipliers at x0 over its free variables
 * (min ||(H x0 + f + Aeq^T nu)_F||, mu = 0), a start for Newton */
static void start_multipliers(qp_boxdual *d, const tlbf_qp_problem *p, const double *hd,
                              const double *x0)
{
    const int n = p->n, me = p->m_eq;
    memset(d->nu, 0, sizeof(double) * (size_t)(me + p->m_ineq));
    if (me == 0) return;
    memset(d->M, 0, sizeof(double) * (size_t)me * me);
    int nf = 0;
    for (int j = 0; j < n; ++j) {
        if (!is_free(p, x0, j)) continue;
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

/* the worst KKT residual of the rows at (x, y), relative to the size of each
 * row's terms: equalities |F|, rows of A max(F, 0) and |F| where mu > 0 */
static double residual(const tlbf_qp_problem *p, const double *x, const double *y, const double *F,
                       const double *rhs)
{
    const int m = p->m_eq + p->m_ineq;
    double worst = 0.0;
    for (int k = 0; k < m; ++k) {
        double r = k < p->m_eq || y[k] > 0.0 ? fabs(F[k]) : fmax(F[k], 0.0);
        if (r == 0.0) continue;
        double s = fabs(rhs[k]);
        for (int j = 0; j < p->n; ++j)
            s += fabs(c_at(p, k, j) * x[j]);
        worst = fmax(worst, s > 0 ? r / s : INFINITY);
    }
    return worst;
}

/* x, multipliers and working set of the dual point into s */
static void fill_solution(qp_boxdual *d, const tlbf_qp_problem *p, const double *hd,
                          tlbf_qp_solution *s)
{
    const int n = p->n, mi = p->m_ineq, me = p->m_eq;
    qp_clear_multipliers(s);
    memset(s->working_set, 0, sizeof(int) * (size_t)qp_mall(p));
    memcpy(s->x, d->x, sizeof(double) * (size_t)n);
    if (me) memcpy(s->lambda_eq, d->nu, sizeof(double) * (size_t)me);
    for (int k = 0; k < mi; ++k) {
        s->lambda_ineq[k] = d->nu[me + k];
        s->working_set[k] = d->nu[me + k] > 0.0;
    }
    ct_y(p, d->nu, d->g);
    for (int j = 0; j < n; ++j) {
        if (is_free(p, d->x, j)) continue;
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

/* trial point y + t dnu (dnu on the rows R), mu projected on >= 0 */
static void trial(qp_boxdual *d, const tlbf_qp_problem *p, int nr, double t)
{
    const int m = p->m_eq + p->m_ineq;
    memcpy(d->nt, d->nu, sizeof(double) * (size_t)m);
    for (int a = 0; a < nr; ++a) {
        int k = d->R[a];
        d->nt[k] += t * d->dnu[a];
        if (k >= p->m_eq && d->nt[k] < 0.0) d->nt[k] = 0.0;
    }
}

int qp_boxdual_solve(qp_boxdual *d, const tlbf_qp_problem *p, const double *hd, const double *x0,
                     int maxit, tlbf_qp_solution *s, int *iters)
{
    const int me = p->m_eq, m = me + p->m_ineq;
    *iters = 0;
    if (m == 0) return TLBF_EINVAL; /* nothing to do: the trivial check */
    for (int k = 0; k < m; ++k)
        d->rhs[k] = k < me ? p->beq[k] : p->b[k - me];
    /* rounding in F grows with the row length */
    const double rtol = fmax(1e-13, 10.0 * p->n * DBL_EPSILON);
    start_multipliers(d, p, hd, x0);
    double theta = evaluate(d, p, hd, d->nu, d->x, d->F);
    for (int it = 0; it < maxit; ++it) {
        if (residual(p, d->x, d->nu, d->F, d->rhs) <= rtol) {
            fill_solution(d, p, hd, s);
            return 0;
        }
        ++*iters;
        int nr = newton_rows(d, p, d->nu, d->F);
        for (int a = 0; a < nr; ++a)
            d->dnu[a] = d->F[d->R[a]];
        if (newton_solve(d, p, hd, d->x, nr, d->dnu)) return TLBF_ENUMERIC;
        double slope = 0.0;
        for (int a = 0; a < nr; ++a)
            slope += d->F[d->R[a]] * d->dnu[a];
        /* Armijo backtracking on the concave theta (ascent) */
        double t = 1.0, theta_t = -INFINITY;
        int accepted = 0;
        for (int ls = 0; ls < 40 && !accepted; ++ls, t *= 0.5) {
            trial(d, p, nr, t);
            theta_t = evaluate(d, p, hd, d->nt, d->xt, d->Ft);
            accepted = theta_t >= theta + 1e-4 * t * slope ||
                residual(p, d->xt, d->nt, d->Ft, d->rhs) <= rtol;
        }
        if (!accepted) return TLBF_ENUMERIC; /* no ascent to rounding: stalled */
        memcpy(d->nu, d->nt, sizeof(double) * (size_t)m);
        memcpy(d->x, d->xt, sizeof(double) * (size_t)p->n);
        memcpy(d->F, d->Ft, sizeof(double) * (size_t)m);
        theta = theta_t;
    }
    return TLBF_EMAXITER;
}
