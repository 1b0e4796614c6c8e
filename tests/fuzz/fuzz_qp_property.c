/* fuzz_qp_property.c - property-based libFuzzer target for the QP solvers.
 *
 * The fuzzer's bytes decode into a QP of any shape: n 1..40, equality rows
 * 0..n+4 (random, duplicated, scaled and dependent rows), inequality rows
 * 0..n+4, bounds of every kind, H identity / diagonal / dense SPD. The
 * problem is feasible by construction (every right-hand side is computed
 * from a known point x0, inequalities and bounds with slack >= 0) unless the
 * bytes ask for an infeasible one, which adds a copy of a constraint with a
 * contradicting right-hand side. Every solver then runs and is checked;
 * each check can be switched off through TLBF_FUZZ_SKIP by its name (every
 * solver) or as name:solver (one solver: active_set, sphere, converged,
 * literal, ipopt); docs/fuzzing.md lists the findings that keep some off by
 * default in tests/fuzz/run.sh:
 *
 *   (always)     return code and status agree and are valid; an "optimal"
 *                objective is the objective of the reported x
 *   kkt          an "optimal" answer passes the KKT certificate (1e-6),
 *                recomputed here from x and the multipliers, and x is
 *                feasible (1e-6, computed here)
 *   objective    an "optimal" objective agrees with the active-set
 *                reference's to 1e-6 relative, where the reference's own
 *                certificate holds
 *   infeasible   an infeasible-by-construction problem is never "optimal"
 *   false_infeasible  an exact solver never calls a problem with a known
 *                feasible point infeasible
 *   feasible     sphere-literal: an "optimal" x is inside its slabs and
 *                satisfies the inequalities and bounds
 *
 * and solvers or shapes are left out by name: wide_eq (problems with more
 * equality rows than variables), sphere, converged (sphere to its own
 * termination: tol 1e-9, 200 iterations; n <= 12), literal (n <= 10, 50
 * iterations), ipopt (n <= 4, 300 iterations: its default 3000 took 37 s on an
 * infeasible input). The limits keep an
 * input well under a second in the ASan build.
 *
 * sphere-literal replaces equalities by slabs of half-width 1e-3 and has no
 * polish (docs/qp.md): its "optimal" means the iteration stalled, so it is
 * held only to the status checks, feasible and infeasible.
 *
 * TLBF_FUZZ_QP_JSON=FILE writes each decoded problem to FILE (before any
 * solver runs, so a crash leaves it): replaying a reproducer with it set
 * gives the QP JSON for `tlbf qpsolve`. */
#include "fuzz_common.h"
#include "tlbf_qp.h"

#include <math.h>

enum { MAX_N = 40, EXTRA_ROWS = 4, MAX_ROWS = MAX_N + EXTRA_ROWS };
#define KKT_TOL 1e-6
#define OBJ_TOL 1e-6
/* Ipopt is held to the same objective tolerance as the others: the
 * certificate now bounds the relative objective error, and Ipopt's second run
 * reaches it (docs/qp.md, "Ipopt's tuning"; it once passed answers 3.4e-6 above
 * the optimum, docs/fuzzing.md). */
#define IPOPT_OBJ_TOL OBJ_TOL
#define FEAS_TOL 1e-6

/* ------------------------------------------------------- byte decoding */

typedef struct bytes {
    const uint8_t *p;
    size_t left;
} bytes;

static unsigned take_u8(bytes *b)
{
    if (!b->left) return 0;
    b->left--;
    return *b->p++;
}

/* a number in [lo, hi] on a grid of 256 steps (exact ties and zeros occur) */
static double take_in(bytes *b, double lo, double hi)
{
    return lo + (hi - lo) * (double)take_u8(b) / 255.0;
}

/* ------------------------------------------------------------ the QP */

typedef struct generated {
    tlbf_qp_problem p;
    int infeasible;   /* by construction */
    double x0[MAX_N]; /* the known feasible point (feasible problems) */
    double H[MAX_N * MAX_N], f[MAX_N], lb[MAX_N], ub[MAX_N];
    double A[MAX_ROWS * MAX_N], b[MAX_ROWS];
    double Aeq[MAX_ROWS * MAX_N], beq[MAX_ROWS];
} generated;

static double row_dot(const double *M, int ld, int row, int n, const double *x)
{
    double s = 0;
    for (int j = 0; j < n; ++j)
        s += M[row + (size_t)j * ld] * x[j];
    return s;
}

static void make_hessian(bytes *in, generated *g, int n)
{
    const unsigned kind = take_u8(in) % 3;
    if (kind == 0) {
        g->p.H = NULL;
        return;
    }
    memset(g->H, 0, sizeof(double) * (size_t)n * n);
    if (kind == 1) {
        for (int j = 0; j < n; ++j)
            g->H[j + j * n] = pow(10.0, take_in(in, -2, 2));
    } else {
        /* H = R^T R + I/2 with R upper triangular: SPD, condition moderate */
        double R[MAX_N * MAX_N] = {0};
        for (int j = 0; j < n; ++j)
            for (int i = 0; i <= j; ++i)
                R[i + j * n] = take_in(in, -1, 1);
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                double s = i == j ? 0.5 : 0.0;
                for (int k = 0; k < n; ++k)
                    s += R[k + i * n] * R[k + j * n];
                g->H[i + j * n] = s;
            }
        for (int j = 0; j < n; ++j) /* exact symmetry for validation */
            for (int i = j + 1; i < n; ++i)
                g->H[j + i * n] = g->H[i + j * n];
    }
    g->p.H = g->H;
    g->p.ldh = n;
}

/* equality rows: random, a copy, a scaled copy, or the sum of two rows */
static void make_equalities(bytes *in, generated *g, int n, int m)
{
    const int ld = m > 0 ? m : 1;
    for (int r = 0; r < m; ++r) {
        const unsigned kind = r > 0 ? take_u8(in) % 4 : 0;
        const int i = r > 0 ? (int)(take_u8(in) % (unsigned)r) : 0;
        const int k = r > 0 ? (int)(take_u8(in) % (unsigned)r) : 0;
        const double scale = take_in(in, -4, 4);
        for (int j = 0; j < n; ++j) {
            double v;
            if (kind == 0)
                v = take_u8(in) % 3 == 0 ? 0.0 : take_in(in, -3, 3);
            else if (kind == 1)
                v = g->Aeq[i + j * ld];
            else if (kind == 2)
                v = scale * g->Aeq[i + j * ld];
            else
                v = g->Aeq[i + j * ld] + g->Aeq[k + j * ld];
            g->Aeq[r + j * ld] = v;
        }
        g->beq[r] = row_dot(g->Aeq, ld, r, n, g->x0);
    }
    g->p.m_eq = m;
    g->p.Aeq = m ? g->Aeq : NULL;
    g->p.beq = m ? g->beq : NULL;
    g->p.ldaeq = ld;
}

static void make_inequalities(bytes *in, generated *g, int n, int m)
{
    const int ld = m > 0 ? m : 1;
    for (int r = 0; r < m; ++r) {
        for (int j = 0; j < n; ++j)
            g->A[r + j * ld] = take_u8(in) % 3 == 0 ? 0.0 : take_in(in, -3, 3);
        const unsigned tight = take_u8(in) % 3;
        g->b[r] = row_dot(g->A, ld, r, n, g->x0) + (tight == 0 ? 0.0 : take_in(in, 0, 5));
    }
    g->p.m_ineq = m;
    g->p.A = m ? g->A : NULL;
    g->p.b = m ? g->b : NULL;
    g->p.lda = ld;
}

/* Make the problem infeasible: the last equality row (or inequality row)
 * becomes a copy of an earlier one with a right-hand side far from it. */
static void make_infeasible(generated *g, int n)
{
    tlbf_qp_problem *p = &g->p;
    if (p->m_eq >= 2) {
        const int ld = p->ldaeq, r = p->m_eq - 1;
        for (int j = 0; j < n; ++j)
            g->Aeq[r + j * ld] = g->Aeq[0 + j * ld];
        double norm2 = 0;
        for (int j = 0; j < n; ++j)
            norm2 += g->Aeq[0 + j * ld] * g->Aeq[0 + j * ld];
        if (norm2 == 0.0) /* a zero row: make it e_0 */
            for (int j = 0; j < n; ++j)
                g->Aeq[0 + j * ld] = g->Aeq[r + j * ld] = j == 0;
        g->beq[0] = row_dot(g->Aeq, ld, 0, n, g->x0);
        g->beq[r] = g->beq[0] + 1.0 + fabs(g->beq[0]);
    } else {
        /* x_0 <= c and -x_0 <= -(c + 1 + |c|), as the first two rows of A */
        const int m = p->m_ineq < 2 ? 2 : p->m_ineq, ld = m;
        double keep[MAX_ROWS * MAX_N];
        memcpy(keep, g->A, sizeof keep);
        for (int r = 0; r < m; ++r)
            for (int j = 0; j < n; ++j)
                g->A[r + j * ld] = r < p->m_ineq ? keep[r + j * p->lda] : 0.0;
        for (int j = 0; j < n; ++j) {
            g->A[0 + j * ld] = j == 0 ? 1.0 : 0.0;
            g->A[1 + j * ld] = j == 0 ? -1.0 : 0.0;
        }
        const double c = g->x0[0];
        g->b[0] = c;
        g->b[1] = -(c + 1.0 + fabs(c));
        p->m_ineq = m;
        p->lda = ld;
        p->A = g->A;
        p->b = g->b;
    }
    g->infeasible = 1;
}

static void generate(const uint8_t *data, size_t size, generated *g)
{
    bytes in = {data, size};
    memset(&g->p, 0, sizeof g->p);
    const int n = 1 + (int)(take_u8(&in) % MAX_N);
    const int m_eq = (int)(take_u8(&in) % (unsigned)(n + EXTRA_ROWS + 1));
    const int m_ineq = (int)(take_u8(&in) % (unsigned)(n + EXTRA_ROWS + 1));
    const int want_infeasible = take_u8(&in) % 4 == 0;
    g->p.n = n;
    g->infeasible = 0;
    make_hessian(&in, g, n);
    for (int j = 0; j < n; ++j) {
        g->x0[j] = take_in(&in, -5, 5);
        g->f[j] = take_in(&in, -10, 10);
        const unsigned kind = take_u8(&in) % 4; /* none, lower, upper, both */
        g->lb[j] = (kind & 1) ? g->x0[j] - take_in(&in, 0, 3) : -INFINITY;
        g->ub[j] = (kind & 2) ? g->x0[j] + take_in(&in, 0, 3) : INFINITY;
    }
    g->p.f = g->f;
    g->p.lb = g->lb;
    g->p.ub = g->ub;
    make_equalities(&in, g, n, m_eq);
    make_inequalities(&in, g, n, m_ineq);
    if (want_infeasible) make_infeasible(g, n);
}

/* ------------------------------------------------------------ checks */

/* max relative violation of the constraints at x, computed here (not by
 * tlbf_qp_kkt_check), with the equalities allowed slab_eps ||row||_2;
 * *where names the worst constraint */
static double violation(const tlbf_qp_problem *p, const double *x, double slab_eps, char *where,
                        size_t where_size)
{
    double v = 0;
    snprintf(where, where_size, "none");
    for (int r = 0; r < p->m_eq; ++r) {
        double norm2 = 0;
        for (int j = 0; j < p->n; ++j)
            norm2 += p->Aeq[r + (size_t)j * p->ldaeq] * p->Aeq[r + (size_t)j * p->ldaeq];
        const double d =
            fabs(row_dot(p->Aeq, p->ldaeq, r, p->n, x) - p->beq[r]) - slab_eps * sqrt(norm2);
        if (d / fmax(1.0, fabs(p->beq[r])) > v) {
            v = d / fmax(1.0, fabs(p->beq[r]));
            snprintf(where, where_size, "equality row %d", r);
        }
    }
    for (int r = 0; r < p->m_ineq; ++r) {
        const double d = (row_dot(p->A, p->lda, r, p->n, x) - p->b[r]) / fmax(1.0, fabs(p->b[r]));
        if (d > v) {
            v = d;
            snprintf(where, where_size, "inequality row %d", r);
        }
    }
    for (int j = 0; j < p->n; ++j) {
        const double lo = isfinite(p->lb[j]) ? (p->lb[j] - x[j]) / fmax(1.0, fabs(p->lb[j])) : 0;
        const double hi = isfinite(p->ub[j]) ? (x[j] - p->ub[j]) / fmax(1.0, fabs(p->ub[j])) : 0;
        if (fmax(lo, hi) > v) {
            v = fmax(lo, hi);
            snprintf(where, where_size, "%s bound of x[%d]", lo > hi ? "lower" : "upper", j);
        }
    }
    return v;
}

typedef struct run_config {
    const char *name;
    const char *check; /* TLBF_FUZZ_SKIP name that leaves it out */
    tlbf_qp_solver solver;
    int max_iter;
    double tol;
    int exact; /* held to the certificate and the reference */
    int slabs; /* equalities as slabs: feasibility within them */
    int max_n; /* larger problems skip it (its cost per input) */
} run_config;

/* a check for one solver: off when its name or "name:solver" is skipped */
static int solver_check(const run_config *c, const char *check)
{
    char both[64];
    snprintf(both, sizeof both, "%s:%s", check, c->check);
    return fuzz_check_enabled(check) && fuzz_check_enabled(both);
}

static void check_status(const char *name, int rc, const tlbf_qp_solution *s, const tlbf_error *err)
{
    fuzz_check_result(name, rc, err, NULL);
    FUZZ_REQUIRE(s->status >= TLBF_QP_OPTIMAL && s->status <= TLBF_QP_INACCURATE,
                 "%s: status %d is not a tlbf_qp_status", name, (int)s->status);
    FUZZ_REQUIRE((rc == TLBF_OK) == (s->status == TLBF_QP_OPTIMAL),
                 "%s: return code %d with status %s", name, rc, tlbf_qp_status_name(s->status));
    FUZZ_REQUIRE(rc == TLBF_OK || (rc == TLBF_EINFEASIBLE && s->status == TLBF_QP_INFEASIBLE) ||
                     (rc == TLBF_EMAXITER && s->status == TLBF_QP_MAXITER) ||
                     (rc == TLBF_ENUMERIC && s->status == TLBF_QP_NUMERICAL) ||
                     (rc == TLBF_ETOLERANCE && s->status == TLBF_QP_INACCURATE),
                 "%s: return code %d (%s) with status %s on a valid problem: %s", name, rc,
                 tlbf_strerror(rc), tlbf_qp_status_name(s->status), err->message);
}

/* an "optimal" answer of an exact solver: certificate, feasibility, objective */
static void check_optimal(const run_config *c, const generated *g, const tlbf_qp_solution *s,
                          const tlbf_qp_solution *ref)
{
    const char *name = c->name;
    const tlbf_qp_problem *p = &g->p;
    FUZZ_REQUIRE(tlbf_all_finite(s->x, (size_t)p->n), "%s: optimal x is not finite", name);
    if (solver_check(c, "kkt")) {
        tlbf_qp_kkt k;
        tlbf_qp_kkt_check(p, s, &k);
        FUZZ_REQUIRE(tlbf_qp_kkt_max(&k) <= KKT_TOL,
                     "%s: optimal but the KKT certificate fails: stationarity %.3g, primal "
                     "%.3g, dual %.3g, complementarity %.3g",
                     name, k.stationarity, k.primal, k.dual, k.complementarity);
        char where[64];
        const double v = violation(p, s->x, 0.0, where, sizeof where);
        FUZZ_REQUIRE(v <= FEAS_TOL, "%s: optimal x violates %s by %.3g", name, where, v);
    }
    const double z = tlbf_qp_objective(p, s->x);
    FUZZ_REQUIRE(fabs(z - s->objective) <= 1e-9 * fmax(1.0, fabs(z)),
                 "%s: reported objective %.17g, x gives %.17g", name, s->objective, z);
    /* the reference is a yardstick only where its own certificate holds */
    tlbf_qp_kkt rk = {0};
    if (ref && ref->status == TLBF_QP_OPTIMAL) tlbf_qp_kkt_check(p, ref, &rk);
    if (ref && ref->status == TLBF_QP_OPTIMAL && tlbf_qp_kkt_max(&rk) <= KKT_TOL &&
        solver_check(c, "objective"))
        FUZZ_REQUIRE(
            fabs(z - ref->objective) <= (c->solver == TLBF_QP_IPOPT ? IPOPT_OBJ_TOL : OBJ_TOL) *
                    fmax(1.0, fabs(ref->objective)),
            "%s: objective %.17g, the active-set reference %.17g", name, z, ref->objective);
}

/* Solve with one configuration and check. ref is the reference's solution
 * (NULL while solving the reference itself). */
static void run_solver(const run_config *c, const generated *g, tlbf_qp_solution *s,
                       const tlbf_qp_solution *ref)
{
    const tlbf_qp_problem *p = &g->p;
    tlbf_qp_options opt;
    tlbf_qp_options_default(&opt);
    if (c->max_iter) opt.max_iter = c->max_iter;
    if (c->tol > 0) opt.tol = c->tol;
    tlbf_error err;
    tlbf_qp_workspace *w = tlbf_qp_alloc(c->solver, p->n, p->m_ineq, p->m_eq, &opt, &err);
    FUZZ_REQUIRE(w != NULL, "%s: tlbf_qp_alloc failed: %s", c->name, err.message);
    const int rc = tlbf_qp_solve(w, p, s, &err);
    tlbf_qp_free(w);
    check_status(c->name, rc, s, &err);
    const int optimal = s->status == TLBF_QP_OPTIMAL;
    if (g->infeasible && solver_check(c, "infeasible"))
        FUZZ_REQUIRE(!optimal, "%s: \"optimal\" on a problem infeasible by construction", c->name);
    if (!g->infeasible && c->exact && solver_check(c, "false_infeasible"))
        FUZZ_REQUIRE(s->status != TLBF_QP_INFEASIBLE,
                     "%s: \"infeasible\" on a problem with a known feasible point", c->name);
    if (!g->infeasible && c->exact && solver_check(c, "inaccurate"))
        FUZZ_REQUIRE(s->status != TLBF_QP_INACCURATE,
                     "%s: \"inaccurate\" (the certificate failed) on a feasible problem: %s",
                     c->name, err.message);
    if (!optimal || g->infeasible) return;
    if (c->exact) {
        check_optimal(c, g, s, ref);
    } else if (c->slabs && solver_check(c, "feasible")) {
        char where[64];
        const double v = violation(p, s->x, opt.slab_eps, where, sizeof where);
        FUZZ_REQUIRE(v <= FEAS_TOL, "%s: optimal x violates %s (equalities as slabs) by %.3g",
                     c->name, where, v);
    }
}

static void write_problem(const tlbf_qp_problem *p)
{
    const char *path = getenv("TLBF_FUZZ_QP_JSON");
    if (!path || !path[0]) return;
    tlbf_error err;
    FUZZ_REQUIRE(tlbf_qp_write_json(path, p, &err) == TLBF_OK, "cannot write %s: %s", path,
                 err.message);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static generated g;
    generate(data, size, &g);
    const tlbf_qp_problem *p = &g.p;
    /* skipped, not clamped: the same bytes decode the same problem whatever
     * the checks, so a reproducer replays under any TLBF_FUZZ_SKIP */
    if (p->m_eq > p->n && !fuzz_check_enabled("wide_eq")) return 0;
    tlbf_error err;
    FUZZ_REQUIRE(tlbf_qp_validate(p, &err) == TLBF_OK, "generated an invalid problem: %s",
                 err.message);
    write_problem(p);

    tlbf_qp_solution ref, s;
    FUZZ_REQUIRE(tlbf_qp_solution_alloc(&ref, p->n, p->m_ineq, p->m_eq, &err) == TLBF_OK &&
                     tlbf_qp_solution_alloc(&s, p->n, p->m_ineq, p->m_eq, &err) == TLBF_OK,
                 "solution allocation: %s", err.message);
    const run_config reference = {"active-set", "active_set", TLBF_QP_ACTIVE_SET, 0, 0, 1, 0,
                                  MAX_N};
    run_solver(&reference, &g, &ref, NULL);

    const run_config others[] = {
        {"sphere", "sphere", TLBF_QP_SPHERE, 0, 0, 1, 0, MAX_N},
        {"sphere-converged", "converged", TLBF_QP_SPHERE, 200, 1e-9, 1, 0, 12},
        {"sphere-literal", "literal", TLBF_QP_SPHERE_LITERAL, 50, 0, 0, 1, 10},
        {"ipopt", "ipopt", TLBF_QP_IPOPT, 300, 0, 1, 0, 4},
    };
    for (size_t i = 0; i < sizeof others / sizeof others[0]; ++i) {
        const run_config c = others[i];
        if (!fuzz_check_enabled(c.check) || p->n > c.max_n) continue;
        run_solver(&c, &g, &s, &ref);
    }
    tlbf_qp_solution_free(&s);
    tlbf_qp_solution_free(&ref);
    return 0;
}
