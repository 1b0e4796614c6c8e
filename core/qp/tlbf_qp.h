/* tlbf_qp.h - dense convex QPs for muscle redundancy (docs/math.md §6-§8).
 *
 * One interface, in MATLAB quadprog's convention:
 *
 *     minimize    1/2 x^T H x + f^T x
 *     subject to  A x <= b          (m_ineq rows)
 *                 Aeq x = beq       (m_eq rows)
 *                 lb <= x <= ub     (entries may be -INFINITY / +INFINITY)
 *
 * H symmetric positive definite (H == NULL means the identity: a fast path).
 * All matrices are column-major with explicit leading dimensions.
 *
 * Multipliers (quadprog's sign convention): lambda_ineq >= 0, lambda_lower >= 0,
 * lambda_upper >= 0, lambda_eq free, and the Lagrangian's stationarity is
 *
 *     H x + f + A^T lambda_ineq + Aeq^T lambda_eq - lambda_lower + lambda_upper = 0.
 *
 * Solvers:
 *   TLBF_QP_SPHERE          Murty's sphere method as in the chapter (docs/math.md §8),
 *                           equalities handled exactly (directions in null(Aeq)),
 *                           finished by the active-set polish of docs/math.md §8.6. Default.
 *   TLBF_QP_SPHERE_LITERAL  the chapter's literal variant: equalities replaced by thin
 *                           slabs |Aeq x - beq| <= eps (eqs. 59-60); no polish.
 *   TLBF_QP_IPOPT           Ipopt (interior point) through its C interface.
 *   TLBF_QP_ACTIVE_SET      reference: Goldfarb-Idnani dual active-set method.
 *
 * Lifecycle (GSL style): tlbf_qp_alloc for a size, tlbf_qp_solve many times (no
 * allocation inside, except what Ipopt does internally), tlbf_qp_free.
 *
 * Working set layout (solution->working_set, options warm start): one int per
 * inequality-type constraint, m_ineq + 2 n entries: [0, m_ineq) rows of A,
 * [m_ineq, m_ineq + n) lower bounds, [m_ineq + n, m_ineq + 2 n) upper bounds;
 * 1 = active (held with equality), 0 = inactive. */
#ifndef TLBF_QP_H
#define TLBF_QP_H

#include "tlbf_base.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------ problem */

typedef struct tlbf_qp_problem {
    int n;           /* number of variables */
    int m_ineq;      /* rows of A */
    int m_eq;        /* rows of Aeq */
    const double *H; /* n x n, leading dimension ldh; NULL = identity */
    int ldh;
    const double *f; /* n; NULL = 0 */
    const double *A; /* m_ineq x n, leading dimension lda (>= m_ineq) */
    int lda;
    const double *b;   /* m_ineq */
    const double *Aeq; /* m_eq x n, leading dimension ldaeq (>= m_eq) */
    int ldaeq;
    const double *beq; /* m_eq */
    const double *lb;  /* n; NULL = no lower bounds; -INFINITY entries allowed */
    const double *ub;  /* n; NULL = no upper bounds; +INFINITY entries allowed */
} tlbf_qp_problem;

/* Check dimensions, finiteness (NaN anywhere, +-Inf outside bounds), magnitudes
 * (every finite entry within TLBF_QP_MAX_MAGNITUDE, so that products in the
 * objective cannot overflow), lb <= ub, symmetry of H. Positive definiteness is checked by the solvers (they factor H).
 * Returns 0, TLBF_EINVAL or TLBF_ENUMERIC with a message naming the element. */
int tlbf_qp_validate(const tlbf_qp_problem *p, tlbf_error *err);
#define TLBF_QP_MAX_MAGNITUDE 1e100

/* 1/2 x^T H x + f^T x */
double tlbf_qp_objective(const tlbf_qp_problem *p, const double *x);

/* ----------------------------------------------------------- solution */

typedef enum tlbf_qp_status {
    TLBF_QP_OPTIMAL = 0,    /* the solver stopped as optimal AND the certificate holds */
    TLBF_QP_INFEASIBLE = 1, /* no point satisfies the constraints */
    TLBF_QP_MAXITER = 2,    /* iteration limit reached */
    TLBF_QP_NUMERICAL = 3,  /* numerical failure (singular system, NaN, ...) */
    TLBF_QP_INACCURATE = 4  /* the solver stopped as optimal, the certificate fails */
} tlbf_qp_status;

const char *tlbf_qp_status_name(tlbf_qp_status s);

/* KKT certificate, computed the same way for every solver (tlbf_qp_kkt_check;
 * definitions in docs/qp.md, "The certificate"). With r = H x + f + A^T l_ineq +
 * Aeq^T l_eq - l_lower + l_upper, and for every constraint i its slack s_i, its
 * right-hand side h_i and its row a_i (a unit row for a bound):
 *   stationarity     ||r|| / max(||Hx||, ||f||, ||A^T l_ineq||, ||Aeq^T l_eq||,
 *                    ||l_lower||, ||l_upper||)
 *   primal           max_i violation_i / max(|h_i|, ||a_i||_1 ||x||)
 *   dual             max(0, -min(l_ineq, l_lower, l_upper)) / ||l||
 *   complementarity  max_i |l_i s_i| / max(|x^T H x|, |f^T x|,
 *                    max_i |l_i| max(|h_i|, ||a_i||_1 ||x||))
 * (max norms; 0/0 counts as 0; a multiplier of an infinite bound counts as a
 * complementarity violation |l_i| / ||l||). Each is relative, so the same
 * tolerance suits problems in newtons and in activations. The abs_ fields are
 * the numerators alone. */
typedef struct tlbf_qp_kkt {
    double stationarity;
    double primal;
    double dual;
    double complementarity;
    double abs_stationarity;    /* ||r|| */
    double abs_primal;          /* max violation */
    double abs_dual;            /* most negative sign-constrained multiplier */
    double abs_complementarity; /* max |l_i s_i| */
} tlbf_qp_kkt;

/* max of the four (relative) residuals */
double tlbf_qp_kkt_max(const tlbf_qp_kkt *k);

typedef struct tlbf_qp_solution {
    int n, m_ineq, m_eq;  /* sizes it was allocated for */
    double *x;            /* n */
    double *lambda_ineq;  /* m_ineq */
    double *lambda_eq;    /* m_eq */
    double *lambda_lower; /* n */
    double *lambda_upper; /* n */
    int *working_set;     /* m_ineq + 2 n (layout above) */
    tlbf_qp_status status;
    int iterations;        /* solver's own iterations (sphere: sphere iterations) */
    int polish_iterations; /* sphere: active-set polish iterations (0 if not run) */
    int polished;          /* sphere: 1 if the polish produced the returned x */
    int trivial;           /* sphere: 1 if the least-norm point was already feasible */
    double objective;
    double raw_objective; /* sphere: objective of the sphere point before polish */
    tlbf_qp_kkt kkt;
} tlbf_qp_solution;

int tlbf_qp_solution_alloc(tlbf_qp_solution *s, int n, int m_ineq, int m_eq, tlbf_error *err);
void tlbf_qp_solution_free(tlbf_qp_solution *s);

/* Fill k from x and the multipliers in s (s->x etc.). No allocation. */
void tlbf_qp_kkt_check(const tlbf_qp_problem *p, const tlbf_qp_solution *s, tlbf_qp_kkt *k);

/* ------------------------------------------------------------ solvers */

typedef enum tlbf_qp_solver {
    TLBF_QP_SPHERE = 0,
    TLBF_QP_SPHERE_LITERAL = 1,
    TLBF_QP_IPOPT = 2,
    TLBF_QP_ACTIVE_SET = 3
} tlbf_qp_solver;

const char *tlbf_qp_solver_name(tlbf_qp_solver s); /* "sphere", "sphere-literal", ... */
int tlbf_qp_solver_from_name(const char *name, tlbf_qp_solver *s, tlbf_error *err);

/* Sphere iterations of the exact variant before the polish (see docs/qp.md:
 * on the benchmark, further iterations do not shorten the polish). */
#define TLBF_QP_SPHERE_DEFAULT_ITERATIONS 3

/* default certificate tolerance (relative residuals, docs/qp.md) */
#define TLBF_QP_DEFAULT_KKT_TOL 1e-8

typedef struct tlbf_qp_options {
    int max_iter;    /* solver iterations (0 = solver's default: sphere exact
                                 TLBF_QP_SPHERE_DEFAULT_ITERATIONS, literal 200, active set
                                 20 (m + n) + 100, Ipopt 3000) */
    double tol;      /* termination tolerance (0 = default: relative objective
                                 decrease per iteration 1e-6 (sphere exact), 1e-9 (literal);
                                 Ipopt's tol 1e-10, plus a rescaled second run
                                 at 1e-12 when the objective is far from 1:
                                 docs/qp.md; setting tol turns that run off) */
    double feas_tol; /* feasibility tolerance for infeasibility decisions (1e-9) */
    /* sphere method */
    double slab_eps;     /* literal variant: slab half-width eps (1e-3, docs/math.md §8.7) */
    double pullback_eps; /* relative pull-back from the boundary (1e-3) */
    int polish;          /* exact variant: run the docs/math.md §8.6 polish (default 1) */
    int quadratic_step;  /* exact variant: stop at the ray's minimum (docs/math.md §8.5); 1 */
    /* warm start (optional; arrays of the problem's size, read only) */
    const double *x0;        /* previous x */
    const int *working_set0; /* previous working set (layout above) */
    /* the certificate every "optimal" must pass: tlbf_qp_kkt_max <= kkt_tol
     * (0 = TLBF_QP_DEFAULT_KKT_TOL) */
    double kkt_tol;
    /* Ipopt: extra options as "name=value" strings (numbers or strings) */
    const char *const *ipopt_options;
    int n_ipopt_options;
} tlbf_qp_options;

/* Defaults (every field; ipopt_options NULL, no warm start). */
void tlbf_qp_options_default(tlbf_qp_options *o);

typedef struct tlbf_qp_workspace tlbf_qp_workspace;

/* Workspace for problems of at most n variables, m_ineq rows of A and m_eq
 * equalities. opt may be NULL (defaults); it is copied. */
tlbf_qp_workspace *tlbf_qp_alloc(tlbf_qp_solver solver, int n, int m_ineq, int m_eq,
                                 const tlbf_qp_options *opt, tlbf_error *err);
void tlbf_qp_free(tlbf_qp_workspace *w);

/* Replace the options (e.g. to set or clear a warm start between solves). */
void tlbf_qp_set_options(tlbf_qp_workspace *w, const tlbf_qp_options *opt);

/* Solve p into s (allocated for p's sizes). Returns 0 when s->status is
 * TLBF_QP_OPTIMAL; TLBF_EINFEASIBLE, TLBF_EMAXITER, TLBF_ETOLERANCE (status
 * inaccurate) or TLBF_ENUMERIC (with s->status set, s filled with the best point
 * found and err saying why) otherwise; TLBF_EINVAL / TLBF_ENUMERIC for bad input
 * (validate's messages, and "H is not positive definite"). The KKT certificate
 * s->kkt is always filled when s->x is, and "optimal" means it is within
 * opt.kkt_tol. Dependent equality rows are allowed (any number of rows): the
 * independent ones are solved for, the others get multiplier 0; rows that
 * contradict each other make the problem infeasible (the message names them). */
int tlbf_qp_solve(tlbf_qp_workspace *w, const tlbf_qp_problem *p, tlbf_qp_solution *s,
                  tlbf_error *err);

/* One-shot convenience: alloc, solve, free. */
int tlbf_qp_solve_once(tlbf_qp_solver solver, const tlbf_qp_problem *p, const tlbf_qp_options *opt,
                       tlbf_qp_solution *s, tlbf_error *err);

/* ---------------------------------------------- infeasibility fallback */

/* Reserve actuators (OpenSim's convention): when Aeq x = beq cannot be met within
 * the bounds, solve instead
 *     minimize 1/2 x^T H x + f^T x + 1/2 w ||r||^2   s.t.  Aeq x + r = beq, A x <= b, lb <= x <= ub
 * over (x, r), r free; always feasible if the bounds and A x <= b are. The
 * augmented problem has n + m_eq variables. tlbf_qp_reserve_storage gives the
 * number of doubles `storage` must hold; out points into storage. */
size_t tlbf_qp_reserve_storage(const tlbf_qp_problem *p);
int tlbf_qp_reserve_problem(const tlbf_qp_problem *p, double weight, tlbf_qp_problem *out,
                            double *storage, tlbf_error *err);

/* ------------------------------------------------------ JSON problems */

/* A problem read from JSON (quadprog names H, f, A, b, Aeq, beq, lb, ub; matrices
 * as arrays of rows; H omitted = identity; bounds may be null or "inf"/"-inf").
 * Owns its arrays. */
typedef struct tlbf_qp_owned {
    tlbf_qp_problem p;
    double *storage;
} tlbf_qp_owned;

int tlbf_qp_read_json(const char *path, tlbf_qp_owned *out, tlbf_error *err);
int tlbf_qp_parse_json(const char *text, const char *name, tlbf_qp_owned *out, tlbf_error *err);
void tlbf_qp_owned_free(tlbf_qp_owned *o);
/* Write p as JSON (same format) to path. */
int tlbf_qp_write_json(const char *path, const tlbf_qp_problem *p, tlbf_error *err);

#ifdef __cplusplus
}
#endif
#endif
