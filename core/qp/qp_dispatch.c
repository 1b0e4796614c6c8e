/* qp_dispatch.c - the top of the QP layer: workspaces, tlbf_qp_solve (input
 * checks, the factorization of H, the dependent equality rows, the warm start,
 * the solver, and the certificate that every "optimal" must pass). */
#include "qp_internal.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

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
    if (!w) return NULL;
    w->solver = solver;
    w->n = n;
    w->mi = m_ineq;
    w->me = m_eq;
    tlbf_qp_set_options(w, opt);
    w->Lh = qp_calloc((size_t)n * n, sizeof(double), err);
    w->hdiag = qp_calloc((size_t)n, sizeof(double), err);
    if (!w->Lh || !w->hdiag || qp_eqp_alloc(&w->eqp, n, m_ineq, m_eq, err) ||
        qp_eqred_alloc(&w->eqred, n, m_eq, err)) {
        tlbf_qp_free(w);
        return NULL;
    }
    if (solver == TLBF_QP_IPOPT || solver == TLBF_QP_ACTIVE_SET) {
        /* room for the crossover trial (crossover): x, multipliers and
         * a start point; its working set and the primal method's */
        w->trial_x = qp_calloc(4 * (size_t)n + (size_t)m_ineq + (size_t)m_eq, sizeof(double), err);
        w->trial_ws = qp_calloc(2 * ((size_t)m_ineq + 2 * (size_t)n), sizeof(int), err);
        if (!w->trial_x || !w->trial_ws) {
            tlbf_qp_free(w);
            return NULL;
        }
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
    if (!w) return;
    free(w->Lh);
    free(w->hdiag);
    free(w->trial_x);
    free(w->trial_ws);
    if (w->eqp.free_idx) qp_eqp_free(&w->eqp);
    if (w->eqred.Q) qp_eqred_free(&w->eqred);
    if (w->sphere) qp_sphere_free(w->sphere);
    if (w->gi) qp_gi_free(w->gi);
    if (w->ipopt) qp_ipopt_free(w->ipopt);
    free(w);
}

void tlbf_qp_set_options(tlbf_qp_workspace *w, const tlbf_qp_options *opt)
{
    if (opt)
        w->opt = *opt;
    else
        tlbf_qp_options_default(&w->opt);
    if (w->opt.feas_tol <= 0) w->opt.feas_tol = 1e-9;
    if (w->opt.slab_eps <= 0) w->opt.slab_eps = 1e-3;
    if (w->opt.pullback_eps <= 0 || w->opt.pullback_eps >= 1) w->opt.pullback_eps = 1e-3;
    if (!(w->opt.kkt_tol > 0)) w->opt.kkt_tol = TLBF_QP_DEFAULT_KKT_TOL;
}

/* positive definiteness: every solver uses the Cholesky factor of H from here */
static int factor_h(tlbf_qp_workspace *w, const tlbf_qp_problem *p, tlbf_error *err)
{
    w->h_diag = 0;
    w->eqp.hd = NULL;
    if (!p->H) return 0;
    /* a diagonal H (the effort QP's weights) is factored in O(n), and the
     * solvers use it without n x n work */
    w->h_diag = 1;
    for (int c = 0; c < p->n && w->h_diag; ++c)
        for (int r = 0; r < p->n; ++r)
            if (r != c && p->H[r + (size_t)c * p->ldh] != 0.0) {
                w->h_diag = 0;
                break;
            }
    if (w->h_diag) {
        double hmin = INFINITY, hmax = 0.0;
        memset(w->Lh, 0, sizeof(double) * (size_t)p->n * p->n);
        for (int j = 0; j < p->n; ++j) {
            double h = p->H[j + (size_t)j * p->ldh];
            if (!(h > 0))
                return tlbf_error_set(err, TLBF_EINVAL,
                                      "qp: H is not positive definite (H[%d][%d] = %g on its "
                                      "diagonal); the QP layer needs a strictly convex objective",
                                      j, j, h);
            w->hdiag[j] = h;
            w->Lh[j + (size_t)j * p->n] = sqrt(h);
            hmin = fmin(hmin, h);
            hmax = fmax(hmax, h);
        }
        if (hmin < 1e-14 * hmax)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "qp: H is not positive definite to working precision "
                                  "(condition number above 1e14)");
        w->eqp.hd = w->hdiag;
        return 0;
    }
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
    return 0;
}

static int check_sizes(const tlbf_qp_workspace *w, const tlbf_qp_problem *p,
                       const tlbf_qp_solution *s, tlbf_error *err)
{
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
    return 0;
}

static void reset_solution(const tlbf_qp_problem *p, tlbf_qp_solution *s)
{
    s->status = TLBF_QP_NUMERICAL;
    s->iterations = 0;
    s->polish_iterations = 0;
    s->polished = 0;
    s->trivial = 0;
    s->raw_objective = NAN;
    qp_clear_multipliers(s);
    memset(s->working_set, 0, sizeof(int) * (size_t)qp_mall(p));
}

/* the warm start (sphere and active set; Ipopt uses x0), then the solver, on
 * the problem with independent equality rows; cause gets the solver's reason
 * for any status but optimal */
static int run_solver(tlbf_qp_workspace *w, const tlbf_qp_problem *pr, tlbf_qp_solution *s,
                      tlbf_error *cause)
{
    if (w->opt.working_set0 && w->solver != TLBF_QP_IPOPT && w->solver != TLBF_QP_SPHERE_LITERAL &&
        qp_try_working_set(&w->eqp, pr, w->opt.working_set0, w->opt.feas_tol, s)) {
        s->status = TLBF_QP_OPTIMAL;
        s->polished = 1;
        return 0;
    }
    switch (w->solver) {
    case TLBF_QP_SPHERE: return qp_sphere_solve(w, pr, s, 0, cause);
    case TLBF_QP_SPHERE_LITERAL: return qp_sphere_solve(w, pr, s, 1, cause);
    case TLBF_QP_ACTIVE_SET: return qp_gi_solve(w->gi, w->Lh, &w->opt, pr, s, cause);
    case TLBF_QP_IPOPT: return qp_ipopt_solve(w, pr, s, cause);
    }
    return tlbf_error_set(cause, TLBF_EINVAL, "unknown solver %d", (int)w->solver);
}

/* An answer that fails the certificate crossed over to an exact vertex: the
 * EQP on the working set the solver ended with, or, when that guess fails (a
 * degenerate vertex: two rows pin x from both sides and Ipopt ended with
 * complementarity 1e-4; the dual active-set method stopped on a working set
 * with dependent rows and multipliers of 1e16), the primal active-set method
 * from the solver's point with that guess. 1 when the result passes the
 * certificate and replaced s. */
static int crossover(tlbf_qp_workspace *w, const tlbf_qp_problem *p,
                           const tlbf_qp_problem *pr, tlbf_qp_solution *s)
{
    /* the trial in the workspace's spare arrays, laid out for p's sizes */
    const int n = p->n, mi = p->m_ineq, me = p->m_eq, mall = qp_mall(p);
    tlbf_qp_solution t = {.n = n,
                          .m_ineq = mi,
                          .m_eq = me,
                          .x = w->trial_x,
                          .lambda_lower = w->trial_x + n,
                          .lambda_upper = w->trial_x + 2 * n,
                          .lambda_ineq = w->trial_x + 3 * n,
                          .lambda_eq = w->trial_x + 3 * n + mi,
                          .working_set = w->trial_ws};
    int ok = qp_try_working_set(&w->eqp, pr, s->working_set, w->opt.feas_tol, &t);
    if (!ok) {
        double *x0 = w->trial_x + 3 * n + mi + me;
        int *W = w->trial_ws + mall, iters = 0;
        memcpy(x0, s->x, sizeof(double) * (size_t)n);
        memcpy(W, s->working_set, sizeof(int) * (size_t)mall);
        ok = qp_primal_active_set(&w->eqp, pr, x0, W, 4 * (n + mi) + 20, w->opt.feas_tol, &t,
                                  &iters) == 0;
    }
    if (!ok) return 0;
    qp_eqred_scatter(&w->eqred, &t);
    tlbf_qp_kkt_check(p, &t, &t.kkt);
    if (!(tlbf_qp_kkt_max(&t.kkt) <= w->opt.kkt_tol)) return 0;
    memcpy(s->x, t.x, sizeof(double) * (size_t)n);
    memcpy(s->lambda_lower, t.lambda_lower, sizeof(double) * (size_t)n);
    memcpy(s->lambda_upper, t.lambda_upper, sizeof(double) * (size_t)n);
    if (mi) memcpy(s->lambda_ineq, t.lambda_ineq, sizeof(double) * (size_t)mi);
    if (me) memcpy(s->lambda_eq, t.lambda_eq, sizeof(double) * (size_t)me);
    memcpy(s->working_set, t.working_set, sizeof(int) * (size_t)mall);
    s->kkt = t.kkt;
    s->objective = tlbf_qp_objective(p, s->x);
    s->polished = 1;
    return 1;
}

/* The dual active-set method calls a problem infeasible when it cannot add a
 * violated row; at a degenerate vertex (dependent active rows, multipliers of
 * 1e5) that row can be violated by rounding only (8e-9). Such an answer, within
 * 1e-6 of feasibility, is crossed over; it becomes "optimal" only if the result
 * passes the certificate. */
static void rescue_near_feasible(tlbf_qp_workspace *w, const tlbf_qp_problem *p,
                                 const tlbf_qp_problem *pr, tlbf_qp_solution *s, tlbf_error *cause)
{
    if (s->status != TLBF_QP_INFEASIBLE || w->solver != TLBF_QP_ACTIVE_SET || !w->trial_x ||
        !(s->kkt.primal <= 1e-6))
        return;
    if (!crossover(w, p, pr, s)) return;
    s->status = TLBF_QP_OPTIMAL;
    tlbf_error_clear(cause);
}

/* An "optimal" answer must pass the certificate on the full problem. Ipopt's
 * interior point, or an active-set answer that fails it, is first crossed
 * over to an exact vertex (crossover). */
static void gate_optimal(tlbf_qp_workspace *w, const tlbf_qp_problem *p, const tlbf_qp_problem *pr,
                         tlbf_qp_solution *s, tlbf_error *cause)
{
    const double tol = w->opt.kkt_tol;
    if (s->status != TLBF_QP_OPTIMAL || tlbf_qp_kkt_max(&s->kkt) <= tol) return;
    if (w->trial_x && crossover(w, p, pr, s)) return;
    s->status = TLBF_QP_INACCURATE;
    tlbf_error_set(cause, TLBF_ETOLERANCE,
                   "the solver stopped as optimal but the KKT certificate fails: stationarity "
                   "%.2e, primal %.2e, dual %.2e, complementarity %.2e (relative; tolerance %.0e)",
                   s->kkt.stationarity, s->kkt.primal, s->kkt.dual, s->kkt.complementarity, tol);
}

/* the return code and message of a finished solve */
static int report(const tlbf_qp_workspace *w, const tlbf_qp_solution *s, const tlbf_error *cause,
                  tlbf_error *err)
{
    const char *name = tlbf_qp_solver_name(w->solver);
    const char *why = cause->code ? cause->message : "no cause given";
    switch (s->status) {
    case TLBF_QP_OPTIMAL: tlbf_error_clear(err); return 0;
    case TLBF_QP_INFEASIBLE:
        return tlbf_error_set(err, TLBF_EINFEASIBLE,
                              "qp (%s): the constraints admit no point (infeasible problem): %s",
                              name, why);
    case TLBF_QP_MAXITER:
        return tlbf_error_set(err, TLBF_EMAXITER,
                              "qp (%s): iteration limit reached after %d iterations%s%s", name,
                              s->iterations, cause->code ? ": " : "", cause->code ? why : "");
    case TLBF_QP_INACCURATE:
        return tlbf_error_set(err, TLBF_ETOLERANCE, "qp (%s): inaccurate: %s", name, why);
    case TLBF_QP_NUMERICAL: break;
    }
    return tlbf_error_set(err, TLBF_ENUMERIC, "qp (%s): numerical failure: %s", name, why);
}

int tlbf_qp_solve(tlbf_qp_workspace *w, const tlbf_qp_problem *p, tlbf_qp_solution *s,
                  tlbf_error *err)
{
    int rc = tlbf_qp_validate(p, err);
    if (rc || (rc = check_sizes(w, p, s, err)) || (rc = factor_h(w, p, err))) return rc;
    reset_solution(p, s);
    tlbf_error cause = {0};
    tlbf_qp_problem pr;
    int solved = 0; /* the solver ran (the reduction found no conflict) */
    rc = qp_eqred_run(&w->eqred, p, w->opt.feas_tol, &pr, &cause);
    if (rc == TLBF_EINFEASIBLE) {
        /* the least-norm point of the independent rows, as the best point */
        memcpy(s->x, w->eqred.xln, sizeof(double) * (size_t)p->n);
        s->status = TLBF_QP_INFEASIBLE;
    } else if (rc) {
        s->status = TLBF_QP_NUMERICAL;
        memset(s->x, 0, sizeof(double) * (size_t)p->n);
    } else {
        solved = 1;
        rc = run_solver(w, &pr, s, &cause);
        if (rc && rc != TLBF_EINFEASIBLE && rc != TLBF_EMAXITER && rc != TLBF_ENUMERIC)
            return tlbf_error_set(err, rc, "qp (%s): %s", tlbf_qp_solver_name(w->solver),
                                  cause.message);
        qp_eqred_scatter(&w->eqred, s);
    }
    s->objective = tlbf_qp_objective(p, s->x);
    if (isnan(s->raw_objective)) s->raw_objective = s->objective;
    tlbf_qp_kkt_check(p, s, &s->kkt);
    if (s->status == TLBF_QP_OPTIMAL &&
        !(isfinite(s->objective) && tlbf_all_finite(s->x, (size_t)p->n))) {
        s->status = TLBF_QP_NUMERICAL;
        tlbf_error_set(&cause, TLBF_ENUMERIC,
                       "the answer or its objective is not finite "
                       "(objective %g)",
                       s->objective);
    }
    if (solved) rescue_near_feasible(w, p, &pr, s, &cause);
    gate_optimal(w, p, &pr, s, &cause);
    return report(w, s, &cause, err);
}

int tlbf_qp_solve_once(tlbf_qp_solver solver, const tlbf_qp_problem *p, const tlbf_qp_options *opt,
                       tlbf_qp_solution *s, tlbf_error *err)
{
    int rc = tlbf_qp_validate(p, err);
    if (rc) return rc;
    tlbf_qp_workspace *w = tlbf_qp_alloc(solver, p->n, p->m_ineq, p->m_eq, opt, err);
    if (!w) return err ? err->code : TLBF_ENOMEM;
    rc = tlbf_qp_solve(w, p, s, err);
    tlbf_qp_free(w);
    return rc;
}
