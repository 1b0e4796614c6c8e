/* qp_linalg.c - the dense linear algebra shared by the solvers: the
 * equality-constrained subproblem (EQP) used by the polish and the warm starts,
 * and least-squares multipliers.
 *
 * Written here by hand on top of LAPACKE/CBLAS: LAPACK offers the
 * factorizations, no packaged library offers a working-set QP step on these
 * dense problems. */
#include "qp_internal.h"

#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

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
    if (mc == 0) return 0;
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
    if (LAPACKE_dsyev_work(LAPACK_COL_MAJOR, 'V', 'L', mc, e->V, mc, e->ev, e->lwork, e->lwork_n) !=
        0)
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

/* the fixed variables (their bound values into x) and the free list; returns nf */
static int eqp_free_set(qp_eqp *e, const tlbf_qp_problem *p, const int *W, double *x)
{
    const int n = p->n, mi = p->m_ineq;
    int nf = 0;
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
    return nf;
}

/* rows (equalities, then active rows of A) restricted to the free variables,
 * equilibrated: unit rows (badly scaled B^T rows would otherwise square their
 * spread in S = C H^-1 C^T); nu is unscaled at the end. Returns mc. */
static int eqp_rows(qp_eqp *e, const tlbf_qp_problem *p, const int *W, const double *x, int nf)
{
    const int n = p->n, mi = p->m_ineq, me = p->m_eq;
    int mc = 0;
    for (int k = 0; k < me; ++k)
        e->rowk[mc++] = k;
    for (int k = 0; k < mi; ++k)
        if (W[k]) e->rowk[mc++] = me + k;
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
        rn = rn > 0 ? 1.0 / sqrt(rn) : 1.0;
        e->rs[r] = rn;
        for (int cc = 0; cc < nf; ++cc)
            e->C[r + (size_t)cc * ldc] *= rn;
        e->d[r] = rhs * rn;
    }
    return mc;
}

/* q = f_F + H_FB x_B (0 coupling for a diagonal H) */
static void eqp_q(qp_eqp *e, const tlbf_qp_problem *p, const double *x, int nf)
{
    for (int c = 0; c < nf; ++c) {
        int j = e->free_idx[c];
        double v = p->f ? p->f[j] : 0.0;
        if (p->H && !e->hd) {
            int cc = 0;
            for (int l = 0; l < p->n; ++l) {
                if (cc < nf && e->free_idx[cc] == l) {
                    ++cc;
                    continue;
                }
                v += p->H[j + (size_t)l * p->ldh] * x[l];
            }
        }
        e->q[c] = v;
    }
}

/* v <- H_FF^{-1} v for k columns of leading dimension ld (L holds the
 * Cholesky factor of a dense H_FF; a diagonal H divides) */
static void eqp_hsolve(const qp_eqp *e, const tlbf_qp_problem *p, int nf, int k, double *v, int ld)
{
    if (!p->H || nf == 0 || k == 0) return;
    if (e->hd) {
        for (int c = 0; c < k; ++c)
            for (int r = 0; r < nf; ++r)
                v[r + (size_t)c * ld] /= e->hd[e->free_idx[r]];
        return;
    }
    LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', nf, k, e->L, nf, v, ld);
}

/* (H_FF x_F)_c */
static double eqp_hff_row(const qp_eqp *e, const tlbf_qp_problem *p, int nf, int c, const double *x)
{
    int j = e->free_idx[c];
    if (!p->H) return x[j];
    if (e->hd) return e->hd[j] * x[j];
    double v = 0.0;
    for (int c2 = 0; c2 < nf; ++c2)
        v += p->H[j + (size_t)e->free_idx[c2] * p->ldh] * x[e->free_idx[c2]];
    return v;
}

/* one step of iterative refinement on the KKT system
 *   H_FF x_F - C_F^T nu = -q,  C_F x_F = d
 * (the range-space solve squares the conditioning of C_F) */
static void eqp_refine(qp_eqp *e, const tlbf_qp_problem *p, int nf, int mc, double *x)
{
    const int ldc = mc > 0 ? mc : 1;
    double *e1 = e->r1, *e2 = e->r2;
    for (int c = 0; c < nf; ++c) {
        double v = -e->q[c] - eqp_hff_row(e, p, nf, c, x);
        for (int r = 0; r < mc; ++r)
            v += e->C[r + (size_t)c * ldc] * e->nu[r];
        e1[c] = v;
    }
    eqp_hsolve(e, p, nf, 1, e1, nf);
    for (int r = 0; r < mc; ++r) {
        double v = e->d[r], w2 = 0.0;
        for (int c = 0; c < nf; ++c) {
            v -= e->C[r + (size_t)c * ldc] * x[e->free_idx[c]];
            w2 += e->C[r + (size_t)c * ldc] * e1[c];
        }
        e2[r] = v - w2;
    }
    if (solve_psd(e, mc, e2) != 0) return;
    for (int c = 0; c < nf; ++c) {
        double v = e1[c];
        for (int r = 0; r < mc; ++r)
            v += e->Y[c + (size_t)r * p->n] * e2[r];
        x[e->free_idx[c]] += v;
    }
    for (int r = 0; r < mc; ++r)
        e->nu[r] += e2[r];
}

/* multipliers of the rows and of the fixed variables' bounds */
static void eqp_multipliers(qp_eqp *e, const tlbf_qp_problem *p, const int *W, int nf, int mc,
                            const double *x, tlbf_qp_solution *s)
{
    const int n = p->n, mi = p->m_ineq, me = p->m_eq;
    qp_clear_multipliers(s);
    for (int r = 0; r < mc; ++r) {
        int k = e->rowk[r];
        if (k < me)
            s->lambda_eq[k] = -e->nu[r];
        else
            s->lambda_ineq[k - me] = -e->nu[r];
    }
    if (nf == n) return;
    if (e->hd)
        for (int j = 0; j < n; ++j)
            e->hx[j] = e->hd[j] * x[j];
    else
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
            if (W[k]) r += p->A[k + (size_t)j * p->lda] * s->lambda_ineq[k];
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

int qp_eqp_solve(qp_eqp *e, const tlbf_qp_problem *p, const int *W, double *x, tlbf_qp_solution *s)
{
    const int n = p->n;
    const int nf = eqp_free_set(e, p, W, x);
    const int mc = eqp_rows(e, p, W, x, nf);
    const int ldc = mc > 0 ? mc : 1;
    e->singular = 0;
    eqp_q(e, p, x, nf);
    /* Y = H_FF^{-1} C_F^T, hq = H_FF^{-1} q */
    for (int r = 0; r < mc; ++r)
        for (int c = 0; c < nf; ++c)
            e->Y[c + (size_t)r * n] = e->C[r + (size_t)c * ldc];
    memcpy(e->hq, e->q, sizeof(double) * (size_t)nf);
    if (p->H && !e->hd && nf > 0) {
        for (int c = 0; c < nf; ++c)
            for (int r = 0; r < nf; ++r)
                e->L[r + (size_t)c * nf] = p->H[e->free_idx[r] + (size_t)e->free_idx[c] * p->ldh];
        if (LAPACKE_dpotrf_work(LAPACK_COL_MAJOR, 'L', nf, e->L, nf) != 0) return TLBF_ENUMERIC;
    }
    eqp_hsolve(e, p, nf, mc, e->Y, n);
    eqp_hsolve(e, p, nf, 1, e->hq, nf);
    /* S = C_F Y, rhs = d + C_F hq */
    if (mc > 0) {
        if (nf > 0) {
            cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, mc, mc, nf, 1.0, e->C, ldc, e->Y,
                        n, 0.0, e->S, mc);
            cblas_dgemv(CblasColMajor, CblasNoTrans, mc, nf, 1.0, e->C, ldc, e->hq, 1, 0.0, e->nu,
                        1);
        } else {
            memset(e->S, 0, sizeof(double) * (size_t)mc * mc);
            memset(e->nu, 0, sizeof(double) * (size_t)mc);
        }
        for (int r = 0; r < mc; ++r)
            e->nu[r] += e->d[r];
        int rc = solve_psd(e, mc, e->nu);
        if (rc) return rc;
    }
    /* x_F = Y nu - hq */
    for (int c = 0; c < nf; ++c) {
        double v = -e->hq[c];
        for (int r = 0; r < mc; ++r)
            v += e->Y[c + (size_t)r * n] * e->nu[r];
        x[e->free_idx[c]] = v;
    }
    if (mc > 0 && nf > 0) eqp_refine(e, p, nf, mc, x);
    for (int r = 0; r < mc; ++r)
        e->nu[r] *= e->rs[r];
    eqp_multipliers(e, p, W, nf, mc, x, s);
    return 0;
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
        if (!W[i] || !qp_con_exists(p, i)) continue;
        double *col = e->Y + (size_t)nc * n;
        memset(col, 0, sizeof(double) * (size_t)n);
        qp_con_axpy(p, i, -1.0, col);
        e->rowk[nc++] = i;
    }
    qp_clear_multipliers(s);
    if (nc == 0) return 0;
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
    if (LAPACKE_dgelsd_work(LAPACK_COL_MAJOR, rows, nc, 1, e->Y, n, bvec, nc > n ? nc : n, e->ev,
                            1e-12, &rank, e->lwork, e->lwork_n, e->iwork) != 0)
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

/* ------------------------------------------------------------ dependent rows */

int qp_eqred_alloc(qp_eqred *r, int n, int me, tlbf_error *err)
{
    memset(r, 0, sizeof *r);
    r->n = n;
    r->me = me;
    qp_allocs a = {err, 0};
    size_t m1 = (size_t)me + 1;
    r->Q = qp_take(&a, (size_t)n * m1, sizeof(double));
    r->tau = qp_take(&a, m1, sizeof(double));
    r->rn = qp_take(&a, m1, sizeof(double));
    r->xln = qp_take(&a, (size_t)n + 1, sizeof(double));
    r->coef = qp_take(&a, m1 * m1, sizeof(double));
    r->jpvt = qp_take(&a, m1, sizeof(int));
    r->keep = qp_take(&a, m1, sizeof(int));
    r->rows = qp_take(&a, m1, sizeof(int));
    r->Aeq = qp_take(&a, (size_t)n * m1, sizeof(double));
    r->beq = qp_take(&a, m1, sizeof(double));
    r->lwork_n = 64 * (n + me + 8);
    r->lwork = qp_take(&a, (size_t)r->lwork_n, sizeof(double));
    if (a.failed) {
        qp_eqred_free(r);
        return TLBF_ENOMEM;
    }
    return 0;
}

void qp_eqred_free(qp_eqred *r)
{
    free(r->Q);
    free(r->tau);
    free(r->rn);
    free(r->xln);
    free(r->coef);
    free(r->jpvt);
    free(r->keep);
    free(r->rows);
    free(r->Aeq);
    free(r->beq);
    free(r->lwork);
    memset(r, 0, sizeof *r);
}

/* Row k dropped by the QR contradicts the kept rows: say which rows it is a
 * combination of (coefficients from R11 c = Q1^T a_k) and by how much beq_k
 * misses their value. R11 is in r->coef (rank x rank, ld rank), Q1 in r->Q. */
static int conflict_message(qp_eqred *r, const tlbf_qp_problem *p, int k, double implied,
                            tlbf_error *err)
{
    const int n = p->n, rk = r->rank;
    if (r->rn[k] == 0.0)
        return tlbf_error_set(err, TLBF_EINFEASIBLE,
                              "equality row %d of Aeq is all zeros but beq[%d] = %.6g", k, k,
                              p->beq[k]);
    /* c = R11^{-1} Q1^T a_k (normalized rows), into r->tau */
    double *c = r->tau;
    for (int a = 0; a < rk; ++a) {
        double v = 0.0;
        for (int j = 0; j < n; ++j)
            v += r->Q[j + (size_t)a * n] * p->Aeq[k + (size_t)j * p->ldaeq];
        c[a] = v;
    }
    for (int a = rk - 1; a >= 0; --a) {
        for (int b = a + 1; b < rk; ++b)
            c[a] -= r->coef[a + (size_t)b * rk] * c[b];
        c[a] /= r->coef[a + (size_t)a * rk];
    }
    char terms[512];
    size_t used = 0;
    double cmax = 0.0;
    for (int a = 0; a < rk; ++a)
        cmax = fmax(cmax, fabs(c[a]));
    int shown = 0;
    terms[0] = '\0';
    for (int a = 0; a < rk && used + 64 < sizeof terms; ++a) {
        int row = r->jpvt[a] - 1;
        double coef = c[a] / r->rn[row]; /* on the row as given */
        if (fabs(c[a]) <= 1e-12 * cmax) continue;
        if (shown == 6) {
            used += (size_t)snprintf(terms + used, sizeof terms - used, " + ...");
            break;
        }
        used += (size_t)snprintf(terms + used, sizeof terms - used, "%s%.6g x row %d",
                                 shown ? " + " : "", coef, row);
        ++shown;
    }
    return tlbf_error_set(err, TLBF_EINFEASIBLE,
                          "equality rows conflict: row %d of Aeq is %s, but beq[%d] = %.10g "
                          "where those rows give %.10g (off by %.3g)",
                          k, terms, k, p->beq[k], implied, p->beq[k] - implied);
}

/* x_ln = Q1 R11^{-T} beq_kept (normalized), the least-norm point of the kept
 * rows; keeps R11 in r->coef and forms Q1 in r->Q */
static int least_norm_point(qp_eqred *r, const tlbf_qp_problem *p)
{
    const int n = p->n, me = p->m_eq, rk = r->rank;
    for (int b = 0; b < rk; ++b)
        for (int a = 0; a < rk; ++a)
            r->coef[a + (size_t)b * rk] = a <= b ? r->Q[a + (size_t)b * n] : 0.0;
    if (rk > 0 &&
        LAPACKE_dorgqr_work(LAPACK_COL_MAJOR, n, rk, rk, r->Q, n, r->tau, r->lwork, r->lwork_n) !=
            0)
        return TLBF_ENUMERIC;
    double *y = r->beq; /* scratch until the kept rows are copied */
    for (int a = 0; a < rk; ++a) {
        int row = r->jpvt[a] - 1;
        double v = p->beq[row] / r->rn[row];
        for (int b = 0; b < a; ++b)
            v -= r->coef[b + (size_t)a * rk] * y[b];
        y[a] = v / r->coef[a + (size_t)a * rk];
    }
    memset(r->xln, 0, sizeof(double) * (size_t)n);
    for (int a = 0; a < rk; ++a)
        for (int j = 0; j < n; ++j)
            r->xln[j] += y[a] * r->Q[j + (size_t)a * n];
    (void)me;
    return 0;
}

int qp_eqred_run(qp_eqred *r, const tlbf_qp_problem *p, double feas_tol, tlbf_qp_problem *out,
                 tlbf_error *err)
{
    const int n = p->n, me = p->m_eq;
    *out = *p;
    r->rank = me;
    for (int k = 0; k < me; ++k)
        r->rows[k] = k;
    if (me == 0) return 0;
    /* pivoted QR of the normalized Aeq^T (a zero row stays a zero column) */
    for (int k = 0; k < me; ++k) {
        double s = 0.0;
        for (int j = 0; j < n; ++j)
            s += p->Aeq[k + (size_t)j * p->ldaeq] * p->Aeq[k + (size_t)j * p->ldaeq];
        r->rn[k] = sqrt(s);
        double inv = s > 0 ? 1.0 / r->rn[k] : 0.0;
        for (int j = 0; j < n; ++j)
            r->Q[j + (size_t)k * n] = p->Aeq[k + (size_t)j * p->ldaeq] * inv;
    }
    memset(r->jpvt, 0, sizeof(int) * (size_t)me);
    int info = LAPACKE_dgeqp3_work(LAPACK_COL_MAJOR, n, me, r->Q, n, r->jpvt, r->tau, r->lwork,
                                   r->lwork_n);
    if (info != 0)
        return tlbf_error_set(err, TLBF_ENUMERIC,
                              "the pivoted QR of Aeq^T failed (LAPACK dgeqp3 info %d)", info);
    const int kmax = me < n ? me : n;
    const double r00 = fabs(r->Q[0]);
    int rk = 0;
    while (rk < kmax && r00 > 0 && fabs(r->Q[rk + (size_t)rk * n]) > 1e-10 * r00)
        ++rk;
    r->rank = rk;
    memset(r->keep, 0, sizeof(int) * (size_t)me);
    for (int a = 0; a < rk; ++a)
        r->keep[r->jpvt[a] - 1] = 1;
    if (rk < me) {
        if (least_norm_point(r, p))
            return tlbf_error_set(err, TLBF_ENUMERIC,
                                  "forming the basis of range(Aeq^T) failed (LAPACK dorgqr)");
        /* each dropped row must agree with the kept ones at x_ln */
        double xn = 0.0;
        for (int j = 0; j < n; ++j)
            xn += r->xln[j] * r->xln[j];
        xn = sqrt(xn);
        for (int k = 0; k < me; ++k) {
            if (r->keep[k]) continue;
            double v = 0.0, vabs = 0.0;
            for (int j = 0; j < n; ++j) {
                double t = p->Aeq[k + (size_t)j * p->ldaeq] * r->xln[j];
                v += t;
                vabs += fabs(t);
            }
            /* x at unit scale at least: where beq and x_ln are at rounding level
             * (1e-15), the miss of a dependent row is rounding too (2.8e-16), and
             * the certificate, relative to the answer's own size, never sees it */
            double scale = fmax(fabs(p->beq[k]), fmax(vabs, r->rn[k] * fmax(xn, 1.0)));
            if (fabs(v - p->beq[k]) > feas_tol * scale || (scale == 0.0 && p->beq[k] != 0.0))
                return conflict_message(r, p, k, v, err);
        }
    }
    /* the kept rows, in their original order and normalized: the solvers then
     * hold every row to the same relative accuracy as the certificate does. A
     * row of norm 1e-15 (the rounding residue of two rows that nearly cancel)
     * is as independent as any once normalized, and the active-set solver,
     * given it as it was, met it only to 3e-2 of its own scale */
    int m = 0;
    for (int k = 0; k < me; ++k)
        if (r->keep[k]) r->rows[m++] = k;
    for (int a = 0; a < rk; ++a) {
        const int k = r->rows[a];
        const double inv = 1.0 / r->rn[k];
        r->beq[a] = p->beq[k] * inv;
        for (int j = 0; j < n; ++j)
            r->Aeq[a + (size_t)j * rk] = p->Aeq[k + (size_t)j * p->ldaeq] * inv;
    }
    out->m_eq = rk;
    out->Aeq = rk ? r->Aeq : NULL;
    out->ldaeq = rk > 0 ? rk : 1;
    out->beq = rk ? r->beq : NULL;
    return 0;
}

void qp_eqred_scatter(const qp_eqred *r, tlbf_qp_solution *s)
{
    /* rows[] ascending, rows[a] >= a: moving from the back never overwrites a
     * value still to be moved; a multiplier of the normalized row a_k / |a_k|
     * is |a_k| times the row's own */
    for (int k = s->m_eq - 1, a = r->rank - 1; k >= 0; --k) {
        if (a >= 0 && r->rows[a] == k)
            s->lambda_eq[k] = s->lambda_eq[a--] / r->rn[k];
        else
            s->lambda_eq[k] = 0.0;
    }
}
