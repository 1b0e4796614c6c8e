/* qp_common.c - the QP interface: validation, KKT certificates, workspaces,
 * solution storage, the equality-constrained subproblem shared by the polish
 * and the warm starts, and the reserve-actuator fallback.
 *
 * The EQP and primal active-set loop are written here by hand: LAPACK offers
 * the factorizations (used through LAPACKE/CBLAS), no packaged library offers
 * a working-set QP step on these dense problems. */
#include "qp_internal.h"

#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------ small helpers */

void *qp_calloc(size_t count, size_t size, tlbf_error *err)
{
    void *p = calloc(count ? count : 1, size ? size : 1);
    if (!p)
        tlbf_error_set(err, TLBF_ENOMEM, "qp: out of memory (%zu x %zu bytes)", count, size);
    return p;
}

void *qp_take(qp_allocs *a, size_t count, size_t size)
{
    void *p = qp_calloc(count, size, a->err);
    a->failed |= !p;
    return p;
}

void qp_hmul(const tlbf_qp_problem *p, const double *x, double *y)
{
    if (!p->H) {
        memcpy(y, x, sizeof(double) * (size_t)p->n);
        return;
    }
    cblas_dgemv(CblasColMajor, CblasNoTrans, p->n, p->n, 1.0, p->H, p->ldh, x, 1, 0.0, y, 1);
}

double tlbf_qp_objective(const tlbf_qp_problem *p, const double *x)
{
    double z = 0.0;
    if (!p->H) {
        for (int j = 0; j < p->n; ++j)
            z += 0.5 * x[j] * x[j];
    } else {
        for (int j = 0; j < p->n; ++j) {
            double hx = 0.0;
            for (int k = 0; k < p->n; ++k)
                hx += p->H[j + (size_t)k * p->ldh] * x[k];
            z += 0.5 * x[j] * hx;
        }
    }
    if (p->f)
        for (int j = 0; j < p->n; ++j)
            z += p->f[j] * x[j];
    return z;
}

const char *tlbf_qp_status_name(tlbf_qp_status s)
{
    switch (s) {
    case TLBF_QP_OPTIMAL: return "optimal";
    case TLBF_QP_INFEASIBLE: return "infeasible";
    case TLBF_QP_MAXITER: return "iteration_limit";
    case TLBF_QP_NUMERICAL: return "numerical_failure";
    }
    return "unknown";
}

const char *tlbf_qp_solver_name(tlbf_qp_solver s)
{
    switch (s) {
    case TLBF_QP_SPHERE: return "sphere";
    case TLBF_QP_SPHERE_LITERAL: return "sphere-literal";
    case TLBF_QP_IPOPT: return "ipopt";
    case TLBF_QP_ACTIVE_SET: return "active-set";
    }
    return "unknown";
}

int tlbf_qp_solver_from_name(const char *name, tlbf_qp_solver *s, tlbf_error *err)
{
    for (int k = 0; k < 4; ++k)
        if (name && !strcmp(name, tlbf_qp_solver_name((tlbf_qp_solver)k))) {
            *s = (tlbf_qp_solver)k;
            return 0;
        }
    return tlbf_error_set(err, TLBF_EINVAL,
                          "unknown QP solver '%s' (use sphere, sphere-literal, ipopt or active-set)",
                          name ? name : "(null)");
}

void tlbf_qp_options_default(tlbf_qp_options *o)
{
    memset(o, 0, sizeof *o);
    o->max_iter = 0;
    o->tol = 0.0;
    o->feas_tol = 1e-9;
    o->slab_eps = 1e-3;
    o->pullback_eps = 1e-3;
    o->polish = 1;
    o->quadratic_step = 1;
}

/* ------------------------------------------------------------ validation */

static int check_finite(const double *v, int count, const char *name, tlbf_error *err)
{
    for (int i = 0; i < count; ++i)
        if (!isfinite(v[i]))
            return tlbf_error_set(err, TLBF_ENUMERIC, "qp: %s[%d] is %s", name, i,
                                  isnan(v[i]) ? "NaN" : "infinite");
    return 0;
}

static int check_matrix(const double *M, int rows, int cols, int ld, const char *name,
                        tlbf_error *err)
{
    if (rows > 0 && ld < rows)
        return tlbf_error_set(err, TLBF_EINVAL, "qp: leading dimension of %s (%d) < rows (%d)",
                              name, ld, rows);
    for (int j = 0; j < cols; ++j)
        for (int i = 0; i < rows; ++i) {
            double v = M[i + (size_t)j * ld];
            if (!isfinite(v))
                return tlbf_error_set(err, TLBF_ENUMERIC, "qp: %s[%d][%d] is %s", name, i, j,
                                      isnan(v) ? "NaN" : "infinite");
        }
    return 0;
}

int tlbf_qp_validate(const tlbf_qp_problem *p, tlbf_error *err)
{
    if (!p)
        return tlbf_error_set(err, TLBF_EINVAL, "qp: no problem given");
    if (p->n <= 0 || p->m_ineq < 0 || p->m_eq < 0)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "qp: bad sizes n=%d m_ineq=%d m_eq=%d (need n > 0, m >= 0)", p->n,
                              p->m_ineq, p->m_eq);
    if ((p->m_ineq > 0 && (!p->A || !p->b)) || (p->m_eq > 0 && (!p->Aeq || !p->beq)))
        return tlbf_error_set(err, TLBF_EINVAL, "qp: A/b or Aeq/beq missing for nonzero rows");
    int rc;
    if (p->H) {
        if ((rc = check_matrix(p->H, p->n, p->n, p->ldh, "H", err)))
            return rc;
        for (int j = 0; j < p->n; ++j)
            for (int i = j + 1; i < p->n; ++i) {
                double a = p->H[i + (size_t)j * p->ldh], b = p->H[j + (size_t)i * p->ldh];
                if (fabs(a - b) > 1e-12 * fmax(1.0, fmax(fabs(a), fabs(b))))
                    return tlbf_error_set(err, TLBF_EINVAL,
                                          "qp: H is not symmetric: H[%d][%d] = %g but H[%d][%d] = %g",
                                          i, j, a, j, i, b);
            }
    }
    if (p->f && (rc = check_finite(p->f, p->n, "f", err)))
        return rc;
    if (p->m_ineq > 0) {
        if ((rc = check_matrix(p->A, p->m_ineq, p->n, p->lda, "A", err)))
            return rc;
        if ((rc = check_finite(p->b, p->m_ineq, "b", err)))
            return rc;
    }
    if (p->m_eq > 0) {
        if ((rc = check_matrix(p->Aeq, p->m_eq, p->n, p->ldaeq, "Aeq", err)))
            return rc;
        if ((rc = check_finite(p->beq, p->m_eq, "beq", err)))
            return rc;
    }
    for (int j = 0; j < p->n; ++j) {
        double l = p->lb ? p->lb[j] : -INFINITY, u = p->ub ? p->ub[j] : INFINITY;
        if (isnan(l) || isnan(u))
            return tlbf_error_set(err, TLBF_ENUMERIC, "qp: %s[%d] is NaN", isnan(l) ? "lb" : "ub", j);
        if (l == INFINITY || u == -INFINITY)
            return tlbf_error_set(err, TLBF_EINVAL, "qp: %s[%d] = %s leaves no feasible x", 
                                  l == INFINITY ? "lb" : "ub", j, l == INFINITY ? "+inf" : "-inf");
        if (l > u)
            return tlbf_error_set(err, TLBF_EINVAL, "qp: lb[%d] = %g > ub[%d] = %g", j, l, j, u);
    }
    return 0;
}

/* ------------------------------------------------------------ KKT */

double qp_primal_violation(const tlbf_qp_problem *p, const double *x)
{
    double v = 0.0;
    for (int k = 0; k < p->m_eq; ++k) {
        double r = -p->beq[k];
        for (int j = 0; j < p->n; ++j)
            r += p->Aeq[k + (size_t)j * p->ldaeq] * x[j];
        v = fmax(v, fabs(r) / fmax(1.0, fabs(p->beq[k])));
    }
    int m = qp_mall(p);
    for (int i = 0; i < m; ++i) {
        if (!qp_con_exists(p, i))
            continue;
        double h = qp_con_h(p, i);
        double s = qp_con_dot(p, i, x) - h;
        if (s < 0)
            v = fmax(v, -s / fmax(1.0, fabs(h)));
    }
    return v;
}

void tlbf_qp_kkt_check(const tlbf_qp_problem *p, const tlbf_qp_solution *s, tlbf_qp_kkt *k)
{
    const int n = p->n;
    const double *x = s->x;
    double hx_norm = 0.0, f_norm = 0.0, st = 0.0;
    /* stationarity, one row at a time (no workspace needed) */
    for (int j = 0; j < n; ++j) {
        double hx = 0.0;
        if (!p->H)
            hx = x[j];
        else
            for (int l = 0; l < n; ++l)
                hx += p->H[j + (size_t)l * p->ldh] * x[l];
        double fj = p->f ? p->f[j] : 0.0;
        double r = hx + fj;
        for (int i = 0; i < p->m_ineq; ++i)
            r += p->A[i + (size_t)j * p->lda] * s->lambda_ineq[i];
        for (int i = 0; i < p->m_eq; ++i)
            r += p->Aeq[i + (size_t)j * p->ldaeq] * s->lambda_eq[i];
        r += -s->lambda_lower[j] + s->lambda_upper[j];
        hx_norm = fmax(hx_norm, fabs(hx));
        f_norm = fmax(f_norm, fabs(fj));
        st = fmax(st, fabs(r));
    }
    k->stationarity = st / fmax(1.0, fmax(hx_norm, f_norm));
    k->primal = qp_primal_violation(p, x);
    double lmax = 0.0, lneg = 0.0;
    for (int i = 0; i < p->m_ineq; ++i) {
        lmax = fmax(lmax, fabs(s->lambda_ineq[i]));
        lneg = fmax(lneg, -s->lambda_ineq[i]);
    }
    for (int i = 0; i < p->m_eq; ++i)
        lmax = fmax(lmax, fabs(s->lambda_eq[i]));
    for (int j = 0; j < n; ++j) {
        lmax = fmax(lmax, fmax(fabs(s->lambda_lower[j]), fabs(s->lambda_upper[j])));
        lneg = fmax(lneg, fmax(-s->lambda_lower[j], -s->lambda_upper[j]));
    }
    double ls = fmax(1.0, lmax);
    k->dual = fmax(0.0, lneg) / ls;
    double c = 0.0;
    int m = qp_mall(p);
    for (int i = 0; i < m; ++i) {
        double l = *qp_con_mult((tlbf_qp_solution *)s, p, i);
        if (l == 0.0)
            continue;
        if (!qp_con_exists(p, i)) {
            c = fmax(c, fabs(l) / ls);
            continue;
        }
        double h = qp_con_h(p, i);
        double sl = qp_con_dot(p, i, x) - h;
        c = fmax(c, fabs(l) * fabs(sl) / (ls * fmax(1.0, fabs(h))));
    }
    k->complementarity = c;
}

double tlbf_qp_kkt_max(const tlbf_qp_kkt *k)
{
    return fmax(fmax(k->stationarity, k->primal), fmax(k->dual, k->complementarity));
}

/* ------------------------------------------------------------ solutions */

int tlbf_qp_solution_alloc(tlbf_qp_solution *s, int n, int m_ineq, int m_eq, tlbf_error *err)
{
    memset(s, 0, sizeof *s);
    if (n <= 0 || m_ineq < 0 || m_eq < 0)
        return tlbf_error_set(err, TLBF_EINVAL, "qp: bad solution sizes n=%d m_ineq=%d m_eq=%d",
                              n, m_ineq, m_eq);
    s->n = n;
    s->m_ineq = m_ineq;
    s->m_eq = m_eq;
    size_t total = (size_t)n * 3 + (size_t)m_ineq + (size_t)m_eq;
    double *buf = qp_calloc(total, sizeof(double), err);
    s->working_set = qp_calloc((size_t)m_ineq + 2 * (size_t)n, sizeof(int), err);
    if (!buf || !s->working_set) {
        free(buf);
        free(s->working_set);
        memset(s, 0, sizeof *s);
        return TLBF_ENOMEM;
    }
    s->x = buf;
    s->lambda_lower = buf + n;
    s->lambda_upper = buf + 2 * n;
    s->lambda_ineq = buf + 3 * n;
    s->lambda_eq = s->lambda_ineq + m_ineq;
    return 0;
}

void tlbf_qp_solution_free(tlbf_qp_solution *s)
{
    if (!s)
        return;
    free(s->x);
    free(s->working_set);
    memset(s, 0, sizeof *s);
}

static void clear_multipliers(tlbf_qp_solution *s)
{
    memset(s->lambda_lower, 0, sizeof(double) * (size_t)s->n);
    memset(s->lambda_upper, 0, sizeof(double) * (size_t)s->n);
    if (s->m_ineq)
        memset(s->lambda_ineq, 0, sizeof(double) * (size_t)s->m_ineq);
    if (s->m_eq)
        memset(s->lambda_eq, 0, sizeof(double) * (size_t)s->m_eq);
}

/* ------------------------------------------------------------ EQP */

int qp_eqp_alloc(qp_eqp *e, int n, int mi, int me, tlbf_error *err)
{
    memset(e, 0, sizeof *e);
    e->n = n;
    e->mi = mi;
    e->me = me;
    int mc = me + mi;
    /* the least-squares multipliers use up to n + me columns */
    int mcl = mc > n + me ? mc : n + me;
    int big = mcl > n ? mcl : n;
    qp_allocs a = {err, 0};
    e->free_idx = qp_take(&a, (size_t)n, sizeof(int));
    e->rowk = qp_take(&a, (size_t)mcl + 1, sizeof(int));
    e->W = qp_take(&a, (size_t)mi + 2 * (size_t)n, sizeof(int));
    e->C = qp_take(&a, (size_t)(mc + 1) * n, sizeof(double));
    e->Y = qp_take(&a, (size_t)n * (mcl + 1), sizeof(double));
    e->L = qp_take(&a, (size_t)n * n, sizeof(double));
    e->S = qp_take(&a, (size_t)(mc + 1) * (mc + 1), sizeof(double));
    e->V = qp_take(&a, (size_t)(mc + 1) * (mc + 1), sizeof(double));
    e->ev = qp_take(&a, (size_t)big + mc + 1, sizeof(double));
    e->iwork = qp_take(&a, 64 * ((size_t)big + 8), sizeof(int));
    e->r1 = qp_take(&a, (size_t)n + 1, sizeof(double));
    e->r2 = qp_take(&a, (size_t)mc + 1, sizeof(double));
    e->rs = qp_take(&a, (size_t)mc + 1, sizeof(double));
    size_t vb = (size_t)big + 1;
    e->q = qp_take(&a, vb, sizeof(double));
    e->hq = qp_take(&a, vb, sizeof(double));
    e->d = qp_take(&a, vb, sizeof(double));
    e->nu = qp_take(&a, vb, sizeof(double));
    e->hx = qp_take(&a, vb, sizeof(double));
    e->xw = qp_take(&a, vb, sizeof(double));
    e->p = qp_take(&a, vb, sizeof(double));
    e->xb = qp_take(&a, vb, sizeof(double));
    e->lwork_n = 128 * (big + mc + 8) + 1024;
    e->lwork = qp_take(&a, (size_t)e->lwork_n, sizeof(double));
    if (a.failed) {
        qp_eqp_free(e);
        return TLBF_ENOMEM;
    }
    return 0;
}

void qp_eqp_free(qp_eqp *e)
{
    free(e->free_idx);
    free(e->rowk);
    free(e->W);
    free(e->C);
    free(e->Y);
    free(e->L);
    free(e->S);
    free(e->V);
    free(e->ev);
    free(e->q);
    free(e->hq);
    free(e->d);
    free(e->nu);
    free(e->hx);
    free(e->xw);
    free(e->p);
    free(e->xb);
    free(e->lwork);
    free(e->iwork);
    free(e->r1);
    free(e->r2);
    free(e->rs);
    memset(e, 0, sizeof *e);
}

/* Solve S nu = rhs (S symmetric PSD, mc x mc): Cholesky, or the pseudo-inverse
 * through the eigen-decomposition when S is singular (dependent active rows). */
static int solve_psd(qp_eqp *e, int mc, double *rhs)
{
    if (mc == 0)
        return 0;
    memcpy(e->V, e->S, sizeof(double) * (size_t)mc * mc);
    if (LAPACKE_dpotrf_work(LAPACK_COL_MAJOR, 'L', mc, e->V, mc) == 0) {
        /* reject numerically singular factors: the pseudo-inverse is safer */
        double dmin = INFINITY, dmax = 0.0;
        for (int i = 0; i < mc; ++i) {
            double dv = fabs(e->V[i + (size_t)i * mc]);
            dmin = fmin(dmin, dv);
            dmax = fmax(dmax, dv);
        }
        if (dmin > 1e-7 * dmax) {
            LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', mc, 1, e->V, mc, rhs, mc);
            return 0;
        }
    }
    e->singular = 1;
    memcpy(e->V, e->S, sizeof(double) * (size_t)mc * mc);
    if (LAPACKE_dsyev_work(LAPACK_COL_MAJOR, 'V', 'L', mc, e->V, mc, e->ev, e->lwork,
                           e->lwork_n) != 0)
        return TLBF_ENUMERIC;
    double emax = fabs(e->ev[mc - 1]);
    double *t = e->xb; /* scratch of size >= mc */
    for (int k = 0; k < mc; ++k) {
        double c = 0.0;
        for (int i = 0; i < mc; ++i)
            c += e->V[i + (size_t)k * mc] * rhs[i];
        t[k] = e->ev[k] > 1e-12 * emax ? c / e->ev[k] : 0.0;
    }
    for (int i = 0; i < mc; ++i) {
        double c = 0.0;
        for (int k = 0; k < mc; ++k)
            c += e->V[i + (size_t)k * mc] * t[k];
        rhs[i] = c;
    }
    return 0;
}

int qp_eqp_solve(qp_eqp *e, const tlbf_qp_problem *p, const int *W, double *x,
                 tlbf_qp_solution *s)
{
    const int n = p->n, mi = p->m_ineq, me = p->m_eq;
    int nf = 0;
    /* fixed variables and their values */
    for (int j = 0; j < n; ++j) {
        int lo = W[mi + j] && p->lb && isfinite(p->lb[j]);
        int up = W[mi + n + j] && p->ub && isfinite(p->ub[j]);
        if (lo)
            x[j] = p->lb[j];
        else if (up)
            x[j] = p->ub[j];
        else
            e->free_idx[nf++] = j;
    }
    /* rows: equalities, then active rows of A */
    int mc = 0;
    for (int k = 0; k < me; ++k)
        e->rowk[mc++] = k;
    for (int k = 0; k < mi; ++k)
        if (W[k])
            e->rowk[mc++] = me + k;
    const int ldc = mc > 0 ? mc : 1;
    for (int r = 0; r < mc; ++r) {
        int k = e->rowk[r];
        const double *row = k < me ? p->Aeq + k : p->A + (k - me);
        int ld = k < me ? p->ldaeq : p->lda;
        double rhs = k < me ? p->beq[k] : p->b[k - me];
        int c = 0;
        double rn = 0.0;
        for (int j = 0; j < n; ++j) {
            double a = row[(size_t)j * ld];
            if (c < nf && e->free_idx[c] == j) {
                e->C[r + (size_t)(c++) * ldc] = a;
                rn += a * a; /* scale by the free part: that is what S sees */
            } else
                rhs -= a * x[j];
        }
        /* equilibrate: unit rows (badly scaled B^T rows would otherwise square
         * their spread in S = C H^-1 C^T); nu is unscaled below */
        rn = rn > 0 ? 1.0 / sqrt(rn) : 1.0;
        e->rs[r] = rn;
        for (int cc = 0; cc < nf; ++cc)
            e->C[r + (size_t)cc * ldc] *= rn;
        e->d[r] = rhs * rn;
    }
    e->singular = 0;
    /* q = f_F + H_FB x_B */
    for (int c = 0; c < nf; ++c) {
        int j = e->free_idx[c];
        double v = p->f ? p->f[j] : 0.0;
        if (p->H) {
            int cc = 0;
            for (int l = 0; l < n; ++l) {
                if (cc < nf && e->free_idx[cc] == l) {
                    ++cc;
                    continue;
                }
                v += p->H[j + (size_t)l * p->ldh] * x[l];
            }
        }
        e->q[c] = v;
    }
    /* Y = H_FF^{-1} C_F^T, hq = H_FF^{-1} q */
    for (int r = 0; r < mc; ++r)
        for (int c = 0; c < nf; ++c)
            e->Y[c + (size_t)r * n] = e->C[r + (size_t)c * ldc];
    memcpy(e->hq, e->q, sizeof(double) * (size_t)nf);
    if (p->H && nf > 0) {
        for (int c = 0; c < nf; ++c)
            for (int r = 0; r < nf; ++r)
                e->L[r + (size_t)c * nf] =
                    p->H[e->free_idx[r] + (size_t)e->free_idx[c] * p->ldh];
        if (LAPACKE_dpotrf_work(LAPACK_COL_MAJOR, 'L', nf, e->L, nf) != 0)
            return TLBF_ENUMERIC;
        if (mc > 0)
            LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', nf, mc, e->L, nf, e->Y, n);
        LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', nf, 1, e->L, nf, e->hq, nf);
    }
    /* S = C_F Y, rhs = d + C_F hq */
    if (mc > 0) {
        if (nf > 0) {
            cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, mc, mc, nf, 1.0, e->C, ldc,
                        e->Y, n, 0.0, e->S, mc);
            cblas_dgemv(CblasColMajor, CblasNoTrans, mc, nf, 1.0, e->C, ldc, e->hq, 1, 0.0,
                        e->nu, 1);
        } else {
            memset(e->S, 0, sizeof(double) * (size_t)mc * mc);
            memset(e->nu, 0, sizeof(double) * (size_t)mc);
        }
        for (int r = 0; r < mc; ++r)
            e->nu[r] += e->d[r];
        int rc = solve_psd(e, mc, e->nu);
        if (rc)
            return rc;
    }
    /* x_F = Y nu - hq */
    for (int c = 0; c < nf; ++c) {
        double v = -e->hq[c];
        for (int r = 0; r < mc; ++r)
            v += e->Y[c + (size_t)r * n] * e->nu[r];
        x[e->free_idx[c]] = v;
    }
    /* one step of iterative refinement on the KKT system
     *   H_FF x_F - C_F^T nu = -q,  C_F x_F = d
     * (the range-space solve squares the conditioning of C_F) */
    if (mc > 0 && nf > 0) {
        double *e1 = e->r1, *e2 = e->r2;
        for (int c = 0; c < nf; ++c) {
            double v = -e->q[c];
            if (p->H) {
                for (int c2 = 0; c2 < nf; ++c2)
                    v -= p->H[e->free_idx[c] + (size_t)e->free_idx[c2] * p->ldh] * x[e->free_idx[c2]];
            } else
                v -= x[e->free_idx[c]];
            for (int r = 0; r < mc; ++r)
                v += e->C[r + (size_t)c * ldc] * e->nu[r];
            e1[c] = v;
        }
        if (p->H)
            LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', nf, 1, e->L, nf, e1, nf);
        for (int r = 0; r < mc; ++r) {
            double v = e->d[r], w2 = 0.0;
            for (int c = 0; c < nf; ++c) {
                v -= e->C[r + (size_t)c * ldc] * x[e->free_idx[c]];
                w2 += e->C[r + (size_t)c * ldc] * e1[c];
            }
            e2[r] = v - w2;
        }
        if (solve_psd(e, mc, e2) == 0) {
            for (int c = 0; c < nf; ++c) {
                double v = e1[c];
                for (int r = 0; r < mc; ++r)
                    v += e->Y[c + (size_t)r * n] * e2[r];
                x[e->free_idx[c]] += v;
            }
            for (int r = 0; r < mc; ++r)
                e->nu[r] += e2[r];
        }
    }
    for (int r = 0; r < mc; ++r)
        e->nu[r] *= e->rs[r];
    /* multipliers */
    clear_multipliers(s);
    for (int r = 0; r < mc; ++r) {
        int k = e->rowk[r];
        if (k < me)
            s->lambda_eq[k] = -e->nu[r];
        else
            s->lambda_ineq[k - me] = -e->nu[r];
    }
    if (nf < n) {
        qp_hmul(p, x, e->hx);
        int c = 0;
        for (int j = 0; j < n; ++j) {
            if (c < nf && e->free_idx[c] == j) {
                ++c;
                continue;
            }
            double r = e->hx[j] + (p->f ? p->f[j] : 0.0);
            for (int k = 0; k < me; ++k)
                r += p->Aeq[k + (size_t)j * p->ldaeq] * s->lambda_eq[k];
            for (int k = 0; k < mi; ++k)
                if (W[k])
                    r += p->A[k + (size_t)j * p->lda] * s->lambda_ineq[k];
            int lo = W[mi + j] && p->lb && isfinite(p->lb[j]);
            int up = W[mi + n + j] && p->ub && isfinite(p->ub[j]);
            if (lo && up) {
                s->lambda_lower[j] = fmax(r, 0.0);
                s->lambda_upper[j] = fmax(-r, 0.0);
            } else if (lo)
                s->lambda_lower[j] = r;
            else
                s->lambda_upper[j] = -r;
        }
    }
    return 0;
}

/* most negative multiplier among the inequality-type constraints in W, scaled */
static int most_negative(const tlbf_qp_problem *p, const int *W, tlbf_qp_solution *s, double tol)
{
    int m = qp_mall(p), worst = -1;
    double lmax = 0.0;
    for (int i = 0; i < m; ++i)
        if (W[i])
            lmax = fmax(lmax, fabs(*qp_con_mult(s, p, i)));
    double thr = -tol * fmax(1.0, lmax), best = thr;
    for (int i = 0; i < m; ++i) {
        if (!W[i])
            continue;
        /* a variable fixed by lb == ub holds both bounds; its sign is free */
        if (i >= p->m_ineq) {
            int j = (i - p->m_ineq) % p->n;
            if (W[p->m_ineq + j] && W[p->m_ineq + p->n + j])
                continue;
        }
        double l = *qp_con_mult(s, p, i);
        if (l < best) {
            best = l;
            worst = i;
        }
    }
    return worst;
}

int qp_primal_active_set(qp_eqp *e, const tlbf_qp_problem *p, double *x, int *W, int maxit,
                         double tol, tlbf_qp_solution *s, int *iters)
{
    const int n = p->n, m = qp_mall(p);
    *iters = 0;
    int restarted = 0;
    for (int i = 0; i < m; ++i)
        if (W[i] && !qp_con_exists(p, i))
            W[i] = 0;
    for (int it = 0; it < maxit; ++it) {
        ++*iters;
        int rc = qp_eqp_solve(e, p, W, e->xw, s);
        if (rc)
            return rc;
        if (e->singular) {
            /* dependent working set (a degenerate guess): restart once from the
             * equalities alone; the loop then adds one blocking constraint at a
             * time */
            int any = 0;
            for (int i = 0; i < m; ++i)
                any |= W[i];
            if (any && !restarted) {
                restarted = 1;
                memset(W, 0, sizeof(int) * (size_t)m);
                continue;
            }
            /* otherwise the pseudo-inverse answer stands if it keeps the
             * equalities */
            for (int k = 0; k < p->m_eq; ++k) {
                double r = -p->beq[k];
                for (int j = 0; j < n; ++j)
                    r += p->Aeq[k + (size_t)j * p->ldaeq] * e->xw[j];
                if (fabs(r) > 1e3 * tol * fmax(1.0, fabs(p->beq[k])))
                    return TLBF_ENUMERIC;
            }
        }
        for (int j = 0; j < n; ++j)
            e->p[j] = e->xw[j] - x[j];
        /* ratio test: every constraint that xw would violate (covers W rows
         * that an inconsistent working set cannot hold) */
        double alpha = 1.0;
        int block = -1;
        for (int i = 0; i < m; ++i) {
            if (!qp_con_exists(p, i))
                continue;
            double h = qp_con_h(p, i);
            double rate = qp_con_dot(p, i, e->p);
            double sl = qp_con_dot(p, i, x) - h;
            if (sl < 0)
                sl = 0;
            if (rate >= 0 || sl + rate >= -1e-13 * fmax(1.0, fabs(h)))
                continue;
            double a = sl / -rate;
            if (a < alpha) {
                alpha = a;
                block = i;
            }
        }
        if (block >= 0) {
            if (W[block])
                return TLBF_ENUMERIC; /* inconsistent working set */
            for (int j = 0; j < n; ++j)
                x[j] += alpha * e->p[j];
            W[block] = 1;
            continue;
        }
        memcpy(x, e->xw, sizeof(double) * (size_t)n);
        int drop = most_negative(p, W, s, tol);
        if (drop < 0) {
            memcpy(s->x, x, sizeof(double) * (size_t)n);
            memcpy(s->working_set, W, sizeof(int) * (size_t)m);
            return 0;
        }
        W[drop] = 0;
    }
    return TLBF_EMAXITER;
}

int qp_try_working_set(qp_eqp *e, const tlbf_qp_problem *p, const int *W0, double tol,
                       tlbf_qp_solution *s)
{
    int m = qp_mall(p);
    for (int i = 0; i < m; ++i)
        e->W[i] = W0[i] && qp_con_exists(p, i);
    if (qp_eqp_solve(e, p, e->W, e->xw, s))
        return 0;
    if (qp_primal_violation(p, e->xw) > tol)
        return 0;
    if (most_negative(p, e->W, s, tol) >= 0)
        return 0;
    memcpy(s->x, e->xw, sizeof(double) * (size_t)p->n);
    memcpy(s->working_set, e->W, sizeof(int) * (size_t)m);
    return 1;
}

int qp_multipliers_lsq(qp_eqp *e, const tlbf_qp_problem *p, const double *x, const int *W,
                       tlbf_qp_solution *s)
{
    const int n = p->n, me = p->m_eq, m = qp_mall(p);
    /* columns: Aeq rows (as +Aeq^T m), then -g_i of W (at most n of them) */
    int nc = 0;
    for (int k = 0; k < me; ++k) {
        for (int j = 0; j < n; ++j)
            e->Y[j + (size_t)nc * n] = p->Aeq[k + (size_t)j * p->ldaeq];
        e->rowk[nc++] = -1 - k;
    }
    for (int i = 0; i < m && nc < n + me; ++i) {
        if (!W[i] || !qp_con_exists(p, i))
            continue;
        double *col = e->Y + (size_t)nc * n;
        memset(col, 0, sizeof(double) * (size_t)n);
        qp_con_axpy(p, i, -1.0, col);
        e->rowk[nc++] = i;
    }
    clear_multipliers(s);
    if (nc == 0)
        return 0;
    /* rhs = -(H x + f) */
    qp_hmul(p, x, e->hx);
    double *rhs = e->q;
    for (int j = 0; j < n; ++j)
        rhs[j] = -(e->hx[j] + (p->f ? p->f[j] : 0.0));
    int rows = n;
    /* dgelsd handles rank deficiency and nc > n; rhs must have max(n, nc) rows */
    double *bvec = e->nu;
    for (int j = 0; j < (nc > n ? nc : n); ++j)
        bvec[j] = j < n ? rhs[j] : 0.0;
    int rank;
    if (LAPACKE_dgelsd_work(LAPACK_COL_MAJOR, rows, nc, 1, e->Y, n, bvec, nc > n ? nc : n,
                            e->ev, 1e-12, &rank, e->lwork, e->lwork_n, e->iwork) != 0)
        return TLBF_ENUMERIC;
    for (int c = 0; c < nc; ++c) {
        int i = e->rowk[c];
        if (i < 0)
            s->lambda_eq[-1 - i] = bvec[c];
        else
            *qp_con_mult(s, p, i) = fmax(0.0, bvec[c]);
    }
    return 0;
}

/* ------------------------------------------------------------ workspaces */

tlbf_qp_workspace *tlbf_qp_alloc(tlbf_qp_solver solver, int n, int m_ineq, int m_eq,
                                 const tlbf_qp_options *opt, tlbf_error *err)
{
    if (n <= 0 || m_ineq < 0 || m_eq < 0) {
        tlbf_error_set(err, TLBF_EINVAL, "qp: bad workspace sizes n=%d m_ineq=%d m_eq=%d", n,
                       m_ineq, m_eq);
        return NULL;
    }
    if ((int)solver < 0 || (int)solver > 3) {
        tlbf_error_set(err, TLBF_EINVAL, "qp: unknown solver %d", (int)solver);
        return NULL;
    }
    tlbf_qp_workspace *w = qp_calloc(1, sizeof *w, err);
    if (!w)
        return NULL;
    w->solver = solver;
    w->n = n;
    w->mi = m_ineq;
    w->me = m_eq;
    tlbf_qp_set_options(w, opt);
    w->Lh = qp_calloc((size_t)n * n, sizeof(double), err);
    if (!w->Lh || qp_eqp_alloc(&w->eqp, n, m_ineq, m_eq, err)) {
        tlbf_qp_free(w);
        return NULL;
    }
    int ok = 0; /* the solver's own workspace */
    switch (solver) {
    case TLBF_QP_SPHERE:
    case TLBF_QP_SPHERE_LITERAL:
        ok = (w->sphere = qp_sphere_alloc(n, m_ineq, m_eq, err)) != NULL;
        break;
    case TLBF_QP_ACTIVE_SET: ok = (w->gi = qp_gi_alloc(n, m_ineq, m_eq, err)) != NULL; break;
    case TLBF_QP_IPOPT: ok = (w->ipopt = qp_ipopt_alloc(n, m_ineq, m_eq, err)) != NULL; break;
    }
    if (!ok) {
        tlbf_qp_free(w);
        return NULL;
    }
    return w;
}

void tlbf_qp_free(tlbf_qp_workspace *w)
{
    if (!w)
        return;
    free(w->Lh);
    if (w->eqp.free_idx)
        qp_eqp_free(&w->eqp);
    if (w->sphere)
        qp_sphere_free(w->sphere);
    if (w->gi)
        qp_gi_free(w->gi);
    if (w->ipopt)
        qp_ipopt_free(w->ipopt);
    free(w);
}

void tlbf_qp_set_options(tlbf_qp_workspace *w, const tlbf_qp_options *opt)
{
    if (opt)
        w->opt = *opt;
    else
        tlbf_qp_options_default(&w->opt);
    if (w->opt.feas_tol <= 0)
        w->opt.feas_tol = 1e-9;
    if (w->opt.slab_eps <= 0)
        w->opt.slab_eps = 1e-3;
    if (w->opt.pullback_eps <= 0 || w->opt.pullback_eps >= 1)
        w->opt.pullback_eps = 1e-3;
}

int tlbf_qp_solve(tlbf_qp_workspace *w, const tlbf_qp_problem *p, tlbf_qp_solution *s,
                  tlbf_error *err)
{
    int rc = tlbf_qp_validate(p, err);
    if (rc)
        return rc;
    if (!w || !s || !s->x)
        return tlbf_error_set(err, TLBF_EINVAL, "qp: workspace or solution missing");
    if (p->n > w->n || p->m_ineq > w->mi || p->m_eq > w->me)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "qp: problem (n=%d, m_ineq=%d, m_eq=%d) larger than the workspace "
                              "(n=%d, m_ineq=%d, m_eq=%d)",
                              p->n, p->m_ineq, p->m_eq, w->n, w->mi, w->me);
    if (s->n != p->n || s->m_ineq != p->m_ineq || s->m_eq != p->m_eq)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "qp: solution allocated for (n=%d, m_ineq=%d, m_eq=%d), problem is "
                              "(n=%d, m_ineq=%d, m_eq=%d)",
                              s->n, s->m_ineq, s->m_eq, p->n, p->m_ineq, p->m_eq);
    /* positive definiteness: every solver factors H once here */
    if (p->H) {
        for (int c = 0; c < p->n; ++c)
            for (int r = 0; r < p->n; ++r)
                w->Lh[r + (size_t)c * p->n] = p->H[r + (size_t)c * p->ldh];
        int info = LAPACKE_dpotrf_work(LAPACK_COL_MAJOR, 'L', p->n, w->Lh, p->n);
        if (info != 0)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "qp: H is not positive definite (Cholesky fails at column %d); "
                                  "the QP layer needs a strictly convex objective",
                                  info > 0 ? info - 1 : 0);
        double dmax = 0, dmin = INFINITY;
        for (int j = 0; j < p->n; ++j) {
            double dv = w->Lh[j + (size_t)j * p->n];
            dmax = fmax(dmax, dv);
            dmin = fmin(dmin, dv);
        }
        if (dmin * dmin < 1e-14 * dmax * dmax)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "qp: H is not positive definite to working precision "
                                  "(condition number above 1e14)");
    }
    s->status = TLBF_QP_NUMERICAL;
    s->iterations = 0;
    s->polish_iterations = 0;
    s->polished = 0;
    s->trivial = 0;
    s->raw_objective = NAN;
    clear_multipliers(s);
    memset(s->working_set, 0, sizeof(int) * (size_t)qp_mall(p));

    /* warm start by working set (sphere and active set; Ipopt uses x0) */
    int done = 0;
    if (w->opt.working_set0 && w->solver != TLBF_QP_IPOPT &&
        w->solver != TLBF_QP_SPHERE_LITERAL) {
        if (qp_try_working_set(&w->eqp, p, w->opt.working_set0, w->opt.feas_tol, s)) {
            s->status = TLBF_QP_OPTIMAL;
            s->polished = 1;
            done = 1;
        }
    }
    if (!done) {
        switch (w->solver) {
        case TLBF_QP_SPHERE: rc = qp_sphere_solve(w, p, s, 0, err); break;
        case TLBF_QP_SPHERE_LITERAL: rc = qp_sphere_solve(w, p, s, 1, err); break;
        case TLBF_QP_ACTIVE_SET: rc = qp_gi_solve(w, p, s, err); break;
        case TLBF_QP_IPOPT: rc = qp_ipopt_solve(w, p, s, err); break;
        }
        if (rc && rc != TLBF_EINFEASIBLE && rc != TLBF_EMAXITER && rc != TLBF_ENUMERIC)
            return rc;
    }
    s->objective = tlbf_qp_objective(p, s->x);
    if (isnan(s->raw_objective))
        s->raw_objective = s->objective;
    tlbf_qp_kkt_check(p, s, &s->kkt);
    switch (s->status) {
    case TLBF_QP_OPTIMAL: tlbf_error_clear(err); return 0;
    case TLBF_QP_INFEASIBLE:
        return tlbf_error_set(err, TLBF_EINFEASIBLE,
                              "qp (%s): the constraints admit no point (infeasible problem)",
                              tlbf_qp_solver_name(w->solver));
    case TLBF_QP_MAXITER:
        return tlbf_error_set(err, TLBF_EMAXITER, "qp (%s): iteration limit reached after %d iterations",
                              tlbf_qp_solver_name(w->solver), s->iterations);
    default:
        if (err && err->code)
            return err->code == TLBF_ENUMERIC ? TLBF_ENUMERIC : tlbf_error_set(err, TLBF_ENUMERIC, "qp (%s): numerical failure: %s", tlbf_qp_solver_name(w->solver), err->message);
        return tlbf_error_set(err, TLBF_ENUMERIC, "qp (%s): numerical failure",
                              tlbf_qp_solver_name(w->solver));
    }
}

int tlbf_qp_solve_once(tlbf_qp_solver solver, const tlbf_qp_problem *p,
                       const tlbf_qp_options *opt, tlbf_qp_solution *s, tlbf_error *err)
{
    int rc = tlbf_qp_validate(p, err);
    if (rc)
        return rc;
    tlbf_qp_workspace *w = tlbf_qp_alloc(solver, p->n, p->m_ineq, p->m_eq, opt, err);
    if (!w)
        return err ? err->code : TLBF_ENOMEM;
    rc = tlbf_qp_solve(w, p, s, err);
    tlbf_qp_free(w);
    return rc;
}

/* ------------------------------------------------------------ reserves */

size_t tlbf_qp_reserve_storage(const tlbf_qp_problem *p)
{
    size_t N = (size_t)p->n + (size_t)p->m_eq;
    return N * N + N + (size_t)p->m_ineq * N + (size_t)p->m_eq * N + 2 * N;
}

int tlbf_qp_reserve_problem(const tlbf_qp_problem *p, double weight, tlbf_qp_problem *out,
                            double *storage, tlbf_error *err)
{
    int rc = tlbf_qp_validate(p, err);
    if (rc)
        return rc;
    if (!(weight > 0) || !isfinite(weight))
        return tlbf_error_set(err, TLBF_EINVAL, "qp: reserve weight must be positive (got %g)",
                              weight);
    const int n = p->n, me = p->m_eq, mi = p->m_ineq, N = n + me;
    double *H = storage, *f = H + (size_t)N * N, *A = f + N, *Aeq = A + (size_t)mi * N,
           *lb = Aeq + (size_t)me * N, *ub = lb + N;
    memset(storage, 0, sizeof(double) * tlbf_qp_reserve_storage(p));
    for (int c = 0; c < n; ++c)
        for (int r = 0; r < n; ++r)
            H[r + (size_t)c * N] = p->H ? p->H[r + (size_t)c * p->ldh] : (r == c);
    for (int k = 0; k < me; ++k)
        H[(n + k) + (size_t)(n + k) * N] = weight;
    for (int j = 0; j < n; ++j)
        f[j] = p->f ? p->f[j] : 0.0;
    for (int c = 0; c < n; ++c)
        for (int r = 0; r < mi; ++r)
            A[r + (size_t)c * (mi > 0 ? mi : 1)] = p->A[r + (size_t)c * p->lda];
    for (int c = 0; c < n; ++c)
        for (int r = 0; r < me; ++r)
            Aeq[r + (size_t)c * me] = p->Aeq[r + (size_t)c * p->ldaeq];
    for (int k = 0; k < me; ++k)
        Aeq[k + (size_t)(n + k) * me] = 1.0;
    for (int j = 0; j < N; ++j) {
        lb[j] = j < n && p->lb ? p->lb[j] : -INFINITY;
        ub[j] = j < n && p->ub ? p->ub[j] : INFINITY;
    }
    memset(out, 0, sizeof *out);
    out->n = N;
    out->m_ineq = mi;
    out->m_eq = me;
    out->H = H;
    out->ldh = N;
    out->f = f;
    out->A = mi ? A : NULL;
    out->lda = mi > 0 ? mi : 1;
    out->b = p->b;
    out->Aeq = me ? Aeq : NULL;
    out->ldaeq = me > 0 ? me : 1;
    out->beq = p->beq;
    out->lb = lb;
    out->ub = ub;
    return 0;
}
