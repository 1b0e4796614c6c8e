/* qp_polish.c - the primal active-set method on the EQP (qp_linalg.c): the
 * sphere method's polish (docs/qp.md), the warm start by a working-set guess
 * and the crossover of Ipopt answers that fail the certificate. */
#include "qp_internal.h"

#include <math.h>
#include <string.h>

/* most negative multiplier among the inequality-type constraints in W, scaled */
static int most_negative(const tlbf_qp_problem *p, const int *W, tlbf_qp_solution *s, double tol)
{
    int m = qp_mall(p), worst = -1;
    double lmax = 0.0;
    for (int i = 0; i < m; ++i)
        if (W[i]) lmax = fmax(lmax, fabs(*qp_con_mult(s, p, i)));
    double thr = -tol * fmax(1.0, lmax), best = thr;
    for (int i = 0; i < m; ++i) {
        if (!W[i]) continue;
        /* a variable fixed by lb == ub holds both bounds; its sign is free */
        if (i >= p->m_ineq) {
            int j = (i - p->m_ineq) % p->n;
            if (W[p->m_ineq + j] && W[p->m_ineq + p->n + j]) continue;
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
        if (W[i] && !qp_con_exists(p, i)) W[i] = 0;
    for (int it = 0; it < maxit; ++it) {
        ++*iters;
        int rc = qp_eqp_solve(e, p, W, e->xw, s);
        if (rc) return rc;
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
                if (fabs(r) > 1e3 * tol * fmax(1.0, fabs(p->beq[k]))) return TLBF_ENUMERIC;
            }
        }
        for (int j = 0; j < n; ++j)
            e->p[j] = e->xw[j] - x[j];
        /* ratio test: every constraint that xw would violate (covers W rows
         * that an inconsistent working set cannot hold) */
        double alpha = 1.0;
        int block = -1;
        for (int i = 0; i < m; ++i) {
            if (!qp_con_exists(p, i)) continue;
            double h = qp_con_h(p, i);
            double rate = qp_con_dot(p, i, e->p);
            double sl = qp_con_dot(p, i, x) - h;
            if (sl < 0) sl = 0;
            if (rate >= 0 || sl + rate >= -1e-13 * fmax(1.0, fabs(h))) continue;
            double a = sl / -rate;
            if (a < alpha) {
                alpha = a;
                block = i;
            }
        }
        if (block >= 0) {
            if (W[block]) return TLBF_ENUMERIC; /* inconsistent working set */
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
    if (qp_eqp_solve(e, p, e->W, e->xw, s)) return 0;
    if (qp_primal_violation(p, e->xw) > tol) return 0;
    if (most_negative(p, e->W, s, tol) >= 0) return 0;
    memcpy(s->x, e->xw, sizeof(double) * (size_t)p->n);
    memcpy(s->working_set, e->W, sizeof(int) * (size_t)m);
    return 1;
}
