/* qp_certificate.c - the KKT certificate, computed the same way for every
 * solver (docs/qp.md, "The certificate"). */
#include "qp_internal.h"

#include <float.h>
#include <math.h>

/* ------------------------------------------------------------ KKT */

/* the solvers' feasibility test (absolute below 1, relative above); the
 * certificate's primal residual is the scale-relative one below */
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
        if (!qp_con_exists(p, i)) continue;
        double h = qp_con_h(p, i);
        double s = qp_con_dot(p, i, x) - h;
        if (s < 0) v = fmax(v, -s / fmax(1.0, fabs(h)));
    }
    return v;
}

/* a / b with 0 / 0 = 0 (b >= 0) */
static double ratio(double a, double b)
{
    if (a == 0.0) return 0.0;
    return b > 0.0 ? a / b : INFINITY;
}

/* max norm of x */
static double norm_inf(const double *x, int n)
{
    double v = 0.0;
    for (int j = 0; j < n; ++j)
        v = fmax(v, fabs(x[j]));
    return v;
}

/* ||a_i||_1 of constraint i (working-set layout; 1 for a bound) */
static double row_norm1(const tlbf_qp_problem *p, int i)
{
    if (i >= p->m_ineq) return 1.0;
    double s = 0.0;
    for (int j = 0; j < p->n; ++j)
        s += fabs(p->A[i + (size_t)j * p->lda]);
    return s;
}

/* stationarity, relative and absolute; *xhx = x^T H x (the row loop has H x) */
static void stationarity(const tlbf_qp_problem *p, const tlbf_qp_solution *s, tlbf_qp_kkt *k,
                         double *xhx)
{
    const int n = p->n;
    const double *x = s->x;
    double r_max = 0, hx_max = 0, f_max = 0, ai_max = 0, ae_max = 0, lo_max = 0, up_max = 0;
    *xhx = 0.0;
    /* one row at a time (no workspace needed) */
    for (int j = 0; j < n; ++j) {
        double hx = 0.0;
        if (!p->H)
            hx = x[j];
        else
            for (int l = 0; l < n; ++l)
                hx += p->H[j + (size_t)l * p->ldh] * x[l];
        *xhx += x[j] * hx;
        double fj = p->f ? p->f[j] : 0.0, ai = 0.0, ae = 0.0;
        for (int i = 0; i < p->m_ineq; ++i)
            ai += p->A[i + (size_t)j * p->lda] * s->lambda_ineq[i];
        for (int i = 0; i < p->m_eq; ++i)
            ae += p->Aeq[i + (size_t)j * p->ldaeq] * s->lambda_eq[i];
        double r = hx + fj + ai + ae - s->lambda_lower[j] + s->lambda_upper[j];
        r_max = fmax(r_max, fabs(r));
        hx_max = fmax(hx_max, fabs(hx));
        f_max = fmax(f_max, fabs(fj));
        ai_max = fmax(ai_max, fabs(ai));
        ae_max = fmax(ae_max, fabs(ae));
        lo_max = fmax(lo_max, fabs(s->lambda_lower[j]));
        up_max = fmax(up_max, fabs(s->lambda_upper[j]));
    }
    double scale = fmax(fmax(hx_max, f_max), fmax(fmax(ai_max, ae_max), fmax(lo_max, up_max)));
    k->abs_stationarity = r_max;
    k->stationarity = ratio(r_max, scale);
}

/* primal residual: equalities and every inequality-type constraint */
static void primal(const tlbf_qp_problem *p, const double *x, double xn, tlbf_qp_kkt *k)
{
    double rel = 0.0, abs_v = 0.0;
    for (int q = 0; q < p->m_eq; ++q) {
        double r = -p->beq[q], a1 = 0.0;
        for (int j = 0; j < p->n; ++j) {
            double a = p->Aeq[q + (size_t)j * p->ldaeq];
            r += a * x[j];
            a1 += fabs(a);
        }
        abs_v = fmax(abs_v, fabs(r));
        rel = fmax(rel, ratio(fabs(r), fmax(fabs(p->beq[q]), a1 * xn)));
    }
    const int m = qp_mall(p);
    for (int i = 0; i < m; ++i) {
        if (!qp_con_exists(p, i)) continue;
        double h = qp_con_h(p, i), sl = qp_con_dot(p, i, x) - h;
        if (sl >= 0) continue;
        abs_v = fmax(abs_v, -sl);
        rel = fmax(rel, ratio(-sl, fmax(fabs(h), row_norm1(p, i) * xn)));
    }
    k->abs_primal = abs_v;
    k->primal = rel;
}

void tlbf_qp_kkt_check(const tlbf_qp_problem *p, const tlbf_qp_solution *s, tlbf_qp_kkt *k)
{
    const int n = p->n, m = qp_mall(p);
    const double *x = s->x;
    const double xn = norm_inf(x, n);
    double xhx, fx = 0.0;
    stationarity(p, s, k, &xhx);
    primal(p, x, xn, k);
    if (p->f)
        for (int j = 0; j < n; ++j)
            fx += p->f[j] * x[j];
    /* signs */
    double lmax = norm_inf(s->lambda_eq, p->m_eq), lneg = 0.0;
    for (int i = 0; i < m; ++i) {
        double l = *qp_con_mult((tlbf_qp_solution *)s, p, i);
        lmax = fmax(lmax, fabs(l));
        lneg = fmax(lneg, -l);
    }
    k->abs_dual = lneg;
    k->dual = ratio(lneg, lmax);
    /* complementarity as a duality gap relative to the objective: the
     * objective of a feasible, stationary point exceeds the optimum by at most
     * sum |l_i s_i|, compared with the size of the objective's terms (x^T H x,
     * f^T x), so the figure bounds the relative objective error. A max over
     * i, a scale built from |l_i| ||a_i|| ||x||, or one that includes the dual
     * terms sum |l_i h_i| (1e9 where multipliers are 1e8 on a nearly
     * determined problem) lets answers 1e-6 to 1e-4 off pass (docs/qp.md, "The
     * certificate"). */
    double cmax = 0.0, gap = 0.0, ghost = 0.0;
    for (int i = 0; i < m; ++i) {
        double l = *qp_con_mult((tlbf_qp_solution *)s, p, i);
        if (l == 0.0) continue;
        if (!qp_con_exists(p, i)) {
            ghost = fmax(ghost, ratio(fabs(l), lmax));
            continue;
        }
        double h = qp_con_h(p, i), sl = qp_con_dot(p, i, x) - h;
        cmax = fmax(cmax, fabs(l * sl));
        /* a slack within the rounding error of evaluating the constraint is
         * zero: nearly dependent active constraints give multipliers of 1e13
         * (not unique) whose product with a 1e-16 slack would otherwise
         * refuse an exact answer */
        double rounding = 8.0 * n * DBL_EPSILON * (fabs(h) + row_norm1(p, i) * xn);
        gap += fabs(l) * fmax(fabs(sl) - rounding, 0.0);
    }
    k->abs_complementarity = cmax;
    k->complementarity = fmax(ghost, ratio(gap, fmax(fabs(xhx), fabs(fx))));
}

double tlbf_qp_kkt_max(const tlbf_qp_kkt *k)
{
    return fmax(fmax(k->stationarity, k->primal), fmax(k->dual, k->complementarity));
}
