/* qp_internal.h - private pieces shared by the QP files (core/qp/qp_*.c).
 *
 * Layers (each file calls only the ones below it; docs/qp.md):
 *   qp_dispatch.c                          alloc/solve/free, certificate gate
 *   qp_sphere.c  qp_ipopt.c                solvers (the sphere's Phase-I calls
 *   qp_active_set.c                        the active-set solver on a small QP)
 *   qp_polish.c                            primal active set on the EQP
 *   qp_linalg.c  qp_certificate.c          EQP, dependent rows; KKT residuals
 *   qp_problem.c  (qp_problem_json.c)      validation, storage, helpers
 *
 * Every inequality-type constraint (rows of A, finite lower and upper bounds) is
 * handled in one form, g_i^T x >= h_i, with the index layout of the working set
 * (tlbf_qp.h): i < m_ineq: g = -A_i, h = -b_i; m_ineq <= i < m_ineq + n: lower
 * bound of x_j (g = e_j, h = lb_j); then upper bounds (g = -e_j, h = -ub_j).
 * The multiplier l_i >= 0 of each then satisfies
 *     H x + f + Aeq^T l_eq - sum_i l_i g_i = 0,
 * which is quadprog's convention term by term. */
#ifndef TLBF_QP_INTERNAL_H
#define TLBF_QP_INTERNAL_H

#include "tlbf_qp.h"

#include <math.h>

/* ---------------------------------------------- constraint access */

static inline int qp_mall(const tlbf_qp_problem *p)
{
    return p->m_ineq + 2 * p->n;
}

/* 1 if constraint i exists (a finite bound, or a row of A) */
static inline int qp_con_exists(const tlbf_qp_problem *p, int i)
{
    if (i < p->m_ineq) return 1;
    i -= p->m_ineq;
    if (i < p->n) return p->lb && isfinite(p->lb[i]);
    i -= p->n;
    return p->ub && isfinite(p->ub[i]);
}

static inline double qp_con_h(const tlbf_qp_problem *p, int i)
{
    if (i < p->m_ineq) return -p->b[i];
    i -= p->m_ineq;
    if (i < p->n) return p->lb[i];
    return -p->ub[i - p->n];
}

/* g_i^T x */
static inline double qp_con_dot(const tlbf_qp_problem *p, int i, const double *x)
{
    if (i < p->m_ineq) {
        double s = 0.0;
        const double *a = p->A + i;
        for (int j = 0; j < p->n; ++j)
            s -= a[(size_t)j * p->lda] * x[j];
        return s;
    }
    i -= p->m_ineq;
    if (i < p->n) return x[i];
    return -x[i - p->n];
}

/* y += alpha g_i */
static inline void qp_con_axpy(const tlbf_qp_problem *p, int i, double alpha, double *y)
{
    if (i < p->m_ineq) {
        const double *a = p->A + i;
        for (int j = 0; j < p->n; ++j)
            y[j] -= alpha * a[(size_t)j * p->lda];
        return;
    }
    i -= p->m_ineq;
    if (i < p->n)
        y[i] += alpha;
    else
        y[i - p->n] -= alpha;
}

/* ||g_i||_2 */
static inline double qp_con_norm(const tlbf_qp_problem *p, int i)
{
    if (i >= p->m_ineq) return 1.0;
    double s = 0.0;
    for (int j = 0; j < p->n; ++j) {
        double a = p->A[i + (size_t)j * p->lda];
        s += a * a;
    }
    return sqrt(s);
}

/* multiplier of constraint i stored in a solution */
static inline double *qp_con_mult(tlbf_qp_solution *s, const tlbf_qp_problem *p, int i)
{
    if (i < p->m_ineq) return &s->lambda_ineq[i];
    i -= p->m_ineq;
    if (i < p->n) return &s->lambda_lower[i];
    return &s->lambda_upper[i - p->n];
}

/* y = H x (identity fast path) */
void qp_hmul(const tlbf_qp_problem *p, const double *x, double *y);

/* ---------------------------------------------- equality-constrained QP (EQP)
 * min 1/2 x^T H x + f^T x s.t. Aeq x = beq and every constraint of W held with
 * equality, by the range-space method on the free variables. Used by the
 * sphere polish (docs/math.md §8.6), by the warm starts and by the multiplier
 * estimates. Sized once. */
typedef struct qp_eqp {
    int n, mi, me; /* capacities */
    int *free_idx; /* n */
    int *rowk;     /* me + mi: row k of Aeq (k < me) or me + row of A */
    int *W;        /* m_all: working set of the primal active-set loop */
    double *C;     /* (me + mi) x n, ld me + mi */
    double *Y;     /* n x (me + mi), ld n */
    double *L;     /* n x n */
    double *S;     /* (me + mi)^2 */
    double *V;     /* (me + mi)^2 */
    double *ev;    /* me + mi */
    double *q, *hq, *d, *nu, *hx, *xw, *p, *xb; /* vectors */
    double *lwork;
    int lwork_n;
    int *iwork;
    double *r1, *r2;  /* refinement residuals: n, me + mi */
    double *rs;       /* row scales of C */
    int singular;     /* last solve needed the pseudo-inverse */
    const double *hd; /* diagonal of H when H is diagonal (set per solve), else NULL */
} qp_eqp;

int qp_eqp_alloc(qp_eqp *e, int n, int mi, int me, tlbf_error *err);
void qp_eqp_free(qp_eqp *e);

/* Solve the EQP on working set W into x (n) and the multipliers of s (all
 * constraints outside W get 0). Returns 0, or TLBF_ENUMERIC (H_FF not PD). */
int qp_eqp_solve(qp_eqp *e, const tlbf_qp_problem *p, const int *W, double *x, tlbf_qp_solution *s);

/* Primal active-set method from a (nearly) feasible x with the working-set
 * guess W (both updated). On success returns 0 with s->x, the multipliers and
 * s->working_set set; otherwise a negative code and s untouched except the
 * multipliers. *iters counts EQP solves. */
int qp_primal_active_set(qp_eqp *e, const tlbf_qp_problem *p, double *x, int *W, int maxit,
                         double tol, tlbf_qp_solution *s, int *iters);

/* Warm start by a working-set guess: solve the EQP on W0 and accept it (fill s,
 * return 1) if it is primal feasible and its multipliers have the right signs
 * within tol; return 0 otherwise (s's multipliers may be overwritten). */
int qp_try_working_set(qp_eqp *e, const tlbf_qp_problem *p, const int *W0, double tol,
                       tlbf_qp_solution *s);

/* Least-squares multipliers at x for the constraints with W[i] != 0 and the
 * equalities: min ||H x + f + Aeq^T m - sum l_i g_i||, then l clamped >= 0. */
int qp_multipliers_lsq(qp_eqp *e, const tlbf_qp_problem *p, const double *x, const int *W,
                       tlbf_qp_solution *s);

/* Max violation of all constraints at x, in the units of the KKT primal residual. */
double qp_primal_violation(const tlbf_qp_problem *p, const double *x);

/* ---------------------------------------------- dependent equality rows
 * A rank-revealing factorization (pivoted QR of the row-normalized Aeq^T) picks
 * the independent rows; a dropped row must agree with the independent ones
 * (else the problem is infeasible, with a message naming the rows). The solvers
 * then see only the independent rows, normalized (reduced problem), and the dropped rows
 * get multiplier 0. Sized once (n x m_eq). */
typedef struct qp_eqred {
    int n, me; /* capacities */
    double *Q; /* n x me: QR of the normalized Aeq^T */
    double *tau, *rn, *xln, *coef, *lwork;
    int *jpvt, *keep, lwork_n;
    int rank;          /* independent rows found by the last qp_eqred_run */
    int *rows;         /* rank: indices of the kept rows, ascending */
    double *Aeq, *beq; /* rank x n (ld rank) and rank: the kept rows, normalized */
} qp_eqred;

int qp_eqred_alloc(qp_eqred *r, int n, int me, tlbf_error *err);
void qp_eqred_free(qp_eqred *r);

/* Find the independent rows of p's equalities. Returns 0 and fills *out with
 * a copy of p that points at the kept rows, each divided by its 2-norm;
 * TLBF_EINFEASIBLE (message: the conflicting rows and by how much, xln in
 * r->xln) when a dropped row contradicts them; TLBF_ENUMERIC if LAPACK fails. */
int qp_eqred_run(qp_eqred *r, const tlbf_qp_problem *p, double feas_tol, tlbf_qp_problem *out,
                 tlbf_error *err);

/* Move the multipliers of the kept rows (s->lambda_eq[0..rank), of the
 * normalized rows) to their rows of the full problem, 0 for the dropped ones. */
void qp_eqred_scatter(const qp_eqred *r, tlbf_qp_solution *s);

/* ---------------------------------------------- box + rows, diagonal H
 * The exact dual Newton method of qp_boxdual.c, for H = NULL or diagonal (hd:
 * its diagonal, NULL = identity), box bounds, equalities and rows of A (few:
 * its systems are (m_eq + active rows)^2). Sized once. */
typedef struct qp_boxdual {
    int n, me, mi;
    double *nu, *nt, *dnu, *F, *Ft, *rhs; /* me + mi: multipliers (nu, mu), ... */
    double *M;                            /* (me + mi)^2 */
    int *R;                               /* me + mi: rows in the Newton system */
    double *g, *x, *xt;                   /* n */
} qp_boxdual;

int qp_boxdual_alloc(qp_boxdual *d, int n, int me, int mi, tlbf_error *err);
void qp_boxdual_free(qp_boxdual *d);

/* Solve from the multipliers suggested by x0. Returns 0 with s->x, the
 * multipliers and s->working_set filled; TLBF_EINVAL when there are no rows,
 * TLBF_EMAXITER / TLBF_ENUMERIC when Newton stalls (s untouched). */
int qp_boxdual_solve(qp_boxdual *d, const tlbf_qp_problem *p, const double *hd, const double *x0,
                     int maxit, tlbf_qp_solution *s, int *iters);

/* ---------------------------------------------- per-solver implementations */

typedef struct qp_sphere qp_sphere;
typedef struct qp_gi qp_gi;
typedef struct qp_ipopt qp_ipopt;

struct tlbf_qp_workspace {
    tlbf_qp_solver solver;
    int n, mi, me;
    tlbf_qp_options opt;
    double *Lh;    /* n x n Cholesky factor of H (lower), checked per solve */
    double *hdiag; /* n: the diagonal of H */
    int h_diag;    /* 1: the last problem's H is diagonal (hdiag holds it) */
    qp_eqp eqp;
    qp_eqred eqred;
    double *trial_x; /* Ipopt: 3 n + mi + me, the crossover trial's x and l */
    int *trial_ws;   /* Ipopt: mi + 2 n */
    qp_sphere *sphere;
    qp_gi *gi;
    qp_ipopt *ipopt;
};

/* The solvers set sol->status and, for every status but optimal, a cause in
 * err (which may be NULL); they return 0, or a negative code for bad input. */
qp_sphere *qp_sphere_alloc(int n, int mi, int me, tlbf_error *err);
void qp_sphere_free(qp_sphere *s);
int qp_sphere_solve(tlbf_qp_workspace *w, const tlbf_qp_problem *p, tlbf_qp_solution *s,
                    int literal, tlbf_error *err);

/* Lh: the Cholesky factor of p->H (ld p->n), unused when p->H is NULL */
qp_gi *qp_gi_alloc(int n, int mi, int me, tlbf_error *err);
void qp_gi_free(qp_gi *g);
int qp_gi_solve(qp_gi *g, const double *Lh, const tlbf_qp_options *opt, const tlbf_qp_problem *p,
                tlbf_qp_solution *s, tlbf_error *err);

qp_ipopt *qp_ipopt_alloc(int n, int mi, int me, tlbf_error *err);
void qp_ipopt_free(qp_ipopt *q);
int qp_ipopt_solve(tlbf_qp_workspace *w, const tlbf_qp_problem *p, tlbf_qp_solution *s,
                   tlbf_error *err);

/* ---------------------------------------------- sphere method internals
 * Shared by qp_sphere.c (the method) and qp_sphere_geom.c (its geometry). */
struct qp_sphere {
    int n, mi, me, mf;   /* capacities; mf = facets incl. slabs */
    double *Q;           /* n x me: pivoted-QR Q of Aeq^T; first re columns span range */
    double *Rq;          /* me x me */
    double *tau;         /* me */
    int *jpvt;           /* me */
    double *nrm;         /* mf: ||P g_i|| */
    double *slab;        /* me: slab half-widths eps ||Aeq_k|| (literal) */
    int *on;             /* mf: facet in use */
    int *fl, nfl;        /* compact list of the facets in use */
    double *fhv;         /* mf: h_i (slabs included) */
    double *Ng;          /* (mi + 2 me) x n: unit normals of rows of A and slabs */
    double *dist, *rate; /* mf */
    int *T;              /* mf touching set */
    double *x, *xr, *xr_prev, *gz, *y, *c, *best, *ntp, *gn, *hv, *nj, *xln, *c0; /* n */
    double *G, *Gv, *Gev, *rhs1, *rhs2, *cw; /* LSCPD Gram (tmax+1)^2 etc. */
    int re_qr;                               /* rank of Aeq from the pivoted QR */
    int nt_all;                              /* facets touching at the last touching() (uncapped) */
    int unbounded;                           /* the last envelope_max found delta unbounded above */
    double t_tol;                            /* their distance bound */
    /* Phase-I with more touching facets than tmax: the unit-rate direction as
     * an EQP (rates fixed on every touching facet, y in null(Aeq)) */
    double *lb1, *ub1, *b1, *zero_eq;
    int *W1;
    tlbf_qp_solution s1;
    int tmax; /* touching facets kept in LSCPD systems */
    double *lwork;
    int lwork_n;
    int *W; /* m_all */
    /* Phase-I steepest ascent: Wolfe's min-norm point of the touching normals,
     * a QP over the simplex solved by the reference solver (qp_active_set.c) */
    qp_gi *gmn;
    tlbf_qp_options omn;
    qp_boxdual bd; /* the polish for H diagonal, bounds and equalities only */
    qp_gi *gfb;    /* the reference solver, when Phase-I finds no interior */
    tlbf_qp_solution smn;
    double *Hmn, *Lmn, *onesmn, *zerosmn;
};

typedef struct sph_ctx {
    const tlbf_qp_problem *p;
    qp_sphere *s;
    int n, mall, mf, re, literal;
    int pexp;         /* 1: P = I - Q1 Q1^T (Q1 = s->Q's first re columns),
                                never formed (O(n re) per use); else P = I */
    const double *hd; /* diagonal of H when H is diagonal (else NULL) */
    double feas_tol;
} sph_ctx;

double sph_f_dot(const sph_ctx *c, int i, const double *v);
double sph_f_h(const sph_ctx *c, int i);
void sph_f_axpy(const sph_ctx *c, int i, double a, double *y);
void sph_project(const sph_ctx *c, double *v);
double sph_dot(const double *a, const double *b, int n);
double sph_nrm2(const double *a, int n);
void sph_axpy(double *x, double a, const double *y, int n);
int sph_bound_var(const sph_ctx *c, int i, double *sg);
const double *sph_stored_normal(const sph_ctx *c, int i);
void sph_normal_axpy(const sph_ctx *c, int i, double a, double *out);
void sph_unit_normal(const sph_ctx *c, int i, double *out);
double sph_ndot(const sph_ctx *c, int i, int j);
void sph_hmul(const sph_ctx *c, const double *x, double *y);
void sph_grad(const sph_ctx *c, const double *x, double *gz);
double sph_yhy(const sph_ctx *c, const double *y);
double sph_fdot_fast(const sph_ctx *c, int i, const double *v);
double sph_distances(const sph_ctx *c, const double *x);
int sph_touching(const sph_ctx *c, double delta, double scale);
void sph_rates(const sph_ctx *c, const double *y);
double sph_step_to_boundary(const sph_ctx *c);
double sph_envelope_max(const sph_ctx *c, double amax, double *delta_out);
int sph_gram_solve(qp_sphere *s, int k, double *rhs);
int sph_build_gram(const sph_ctx *c, int nt, const double *gz, int with_grad);
void sph_combine(const sph_ctx *c, int nt, const double *coef, const double *gz, int with_grad,
                 double *y);

/* ---------------------------------------------- helpers (qp_problem.c) */

/* calloc that reports ENOMEM through err */
void *qp_calloc(size_t count, size_t size, tlbf_error *err);

/* The allocations of one workspace: qp_take is qp_calloc and records a
 * failure, so that one test of `failed` replaces a test of every member. */
typedef struct qp_allocs {
    tlbf_error *err;
    int failed;
} qp_allocs;
void *qp_take(qp_allocs *a, size_t count, size_t size);

/* every multiplier of s set to 0 */
void qp_clear_multipliers(tlbf_qp_solution *s);

/* "row 3 of A", "lower bound of x[2]", ... for constraint i (working-set layout) */
void qp_con_describe(const tlbf_qp_problem *p, int i, char *buf, size_t size);

#endif
