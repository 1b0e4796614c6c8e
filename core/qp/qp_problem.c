/* qp_problem.c - the bottom of the QP layer: allocation helpers, the
 * objective and H x, names, default options, problem validation, solution
 * storage and the reserve-actuator problem. Calls nothing else in core/qp. */
#include "qp_internal.h"

#include <cblas.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------ small helpers */

void *qp_calloc(size_t count, size_t size, tlbf_error *err)
{
    void *p = calloc(count ? count : 1, size ? size : 1);
    if (!p) tlbf_error_set(err, TLBF_ENOMEM, "qp: out of memory (%zu x %zu bytes)", count, size);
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
    case TLBF_QP_INACCURATE: return "inaccurate";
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
    return tlbf_error_set(
        err, TLBF_EINVAL,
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
    o->kkt_tol = TLBF_QP_DEFAULT_KKT_TOL;
}

/* ------------------------------------------------------------ validation */

static int too_large(double v, const char *name, int i, int j, tlbf_error *err)
{
    char where[48];
    if (j >= 0)
        snprintf(where, sizeof where, "%s[%d][%d]", name, i, j);
    else
        snprintf(where, sizeof where, "%s[%d]", name, i);
    return tlbf_error_set(err, TLBF_EINVAL,
                          "qp: %s = %g is too large (|value| > %g: the objective's products "
                          "would overflow double precision); rescale the problem",
                          where, v, TLBF_QP_MAX_MAGNITUDE);
}

static int check_finite(const double *v, int count, const char *name, tlbf_error *err)
{
    for (int i = 0; i < count; ++i) {
        if (!isfinite(v[i]))
            return tlbf_error_set(err, TLBF_ENUMERIC, "qp: %s[%d] is %s", name, i,
                                  isnan(v[i]) ? "NaN" : "infinite");
        if (fabs(v[i]) > TLBF_QP_MAX_MAGNITUDE) return too_large(v[i], name, i, -1, err);
    }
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
            if (fabs(v) > TLBF_QP_MAX_MAGNITUDE) return too_large(v, name, i, j, err);
        }
    return 0;
}

int tlbf_qp_validate(const tlbf_qp_problem *p, tlbf_error *err)
{
    if (!p) return tlbf_error_set(err, TLBF_EINVAL, "qp: no problem given");
    if (p->n <= 0 || p->m_ineq < 0 || p->m_eq < 0)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "qp: bad sizes n=%d m_ineq=%d m_eq=%d (need n > 0, m >= 0)", p->n,
                              p->m_ineq, p->m_eq);
    if ((p->m_ineq > 0 && (!p->A || !p->b)) || (p->m_eq > 0 && (!p->Aeq || !p->beq)))
        return tlbf_error_set(err, TLBF_EINVAL, "qp: A/b or Aeq/beq missing for nonzero rows");
    int rc;
    if (p->H) {
        if ((rc = check_matrix(p->H, p->n, p->n, p->ldh, "H", err))) return rc;
        for (int j = 0; j < p->n; ++j)
            for (int i = j + 1; i < p->n; ++i) {
                double a = p->H[i + (size_t)j * p->ldh], b = p->H[j + (size_t)i * p->ldh];
                if (fabs(a - b) > 1e-12 * fmax(1.0, fmax(fabs(a), fabs(b))))
                    return tlbf_error_set(
                        err, TLBF_EINVAL,
                        "qp: H is not symmetric: H[%d][%d] = %g but H[%d][%d] = %g", i, j, a, j, i,
                        b);
            }
    }
    if (p->f && (rc = check_finite(p->f, p->n, "f", err))) return rc;
    if (p->m_ineq > 0) {
        if ((rc = check_matrix(p->A, p->m_ineq, p->n, p->lda, "A", err))) return rc;
        if ((rc = check_finite(p->b, p->m_ineq, "b", err))) return rc;
    }
    if (p->m_eq > 0) {
        if ((rc = check_matrix(p->Aeq, p->m_eq, p->n, p->ldaeq, "Aeq", err))) return rc;
        if ((rc = check_finite(p->beq, p->m_eq, "beq", err))) return rc;
    }
    for (int j = 0; j < p->n; ++j) {
        double l = p->lb ? p->lb[j] : -INFINITY, u = p->ub ? p->ub[j] : INFINITY;
        if (isnan(l) || isnan(u))
            return tlbf_error_set(err, TLBF_ENUMERIC, "qp: %s[%d] is NaN", isnan(l) ? "lb" : "ub",
                                  j);
        if (l == INFINITY || u == -INFINITY)
            return tlbf_error_set(err, TLBF_EINVAL, "qp: %s[%d] = %s leaves no feasible x",
                                  l == INFINITY ? "lb" : "ub", j, l == INFINITY ? "+inf" : "-inf");
        if (l > u)
            return tlbf_error_set(err, TLBF_EINVAL, "qp: lb[%d] = %g > ub[%d] = %g", j, l, j, u);
        if (isfinite(l) && fabs(l) > TLBF_QP_MAX_MAGNITUDE) return too_large(l, "lb", j, -1, err);
        if (isfinite(u) && fabs(u) > TLBF_QP_MAX_MAGNITUDE) return too_large(u, "ub", j, -1, err);
    }
    return 0;
}

/* ------------------------------------------------------------ solutions */

int tlbf_qp_solution_alloc(tlbf_qp_solution *s, int n, int m_ineq, int m_eq, tlbf_error *err)
{
    memset(s, 0, sizeof *s);
    if (n <= 0 || m_ineq < 0 || m_eq < 0)
        return tlbf_error_set(err, TLBF_EINVAL, "qp: bad solution sizes n=%d m_ineq=%d m_eq=%d", n,
                              m_ineq, m_eq);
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
    if (!s) return;
    free(s->x);
    free(s->working_set);
    memset(s, 0, sizeof *s);
}

void qp_clear_multipliers(tlbf_qp_solution *s)
{
    memset(s->lambda_lower, 0, sizeof(double) * (size_t)s->n);
    memset(s->lambda_upper, 0, sizeof(double) * (size_t)s->n);
    if (s->m_ineq) memset(s->lambda_ineq, 0, sizeof(double) * (size_t)s->m_ineq);
    if (s->m_eq) memset(s->lambda_eq, 0, sizeof(double) * (size_t)s->m_eq);
}

void qp_con_describe(const tlbf_qp_problem *p, int i, char *buf, size_t size)
{
    if (i < p->m_ineq)
        snprintf(buf, size, "row %d of A", i);
    else if (i < p->m_ineq + p->n)
        snprintf(buf, size, "lower bound of x[%d]", i - p->m_ineq);
    else
        snprintf(buf, size, "upper bound of x[%d]", i - p->m_ineq - p->n);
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
    if (rc) return rc;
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
