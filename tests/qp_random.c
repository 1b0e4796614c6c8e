/* qp_random.c - seeded random QPs of every shape (tests/qp_random.h). */
#include "qp_random.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* splitmix64: a small, well-mixed, portable stream */
typedef struct rng {
    uint64_t s;
} rng;

static uint64_t next_u64(rng *r)
{
    uint64_t z = (r->s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

/* uniform in [0, 1) */
static double unif(rng *r)
{
    return (double)(next_u64(r) >> 11) / 9007199254740992.0;
}
/* uniform in [a, b) */
static double range(rng *r, double a, double b)
{
    return a + (b - a) * unif(r);
}
/* uniform integer in [0, k) */
static int pick(rng *r, int k)
{
    return k > 0 ? (int)(next_u64(r) % (uint64_t)k) : 0;
}

void qp_random_shape_from_seed(uint64_t seed, qp_random_shape *sh)
{
    rng r = {seed * 0x2545F4914F6CDD1DULL + 1};
    memset(sh, 0, sizeof *sh);
    sh->n = 1 + pick(&r, 30);
    sh->m_eq = pick(&r, sh->n + 4);
    sh->m_dep = sh->m_eq > 1 ? pick(&r, sh->m_eq) : 0;
    sh->m_ineq = pick(&r, 3) == 0 ? 0 : pick(&r, sh->n + 2);
    sh->bounds = pick(&r, 3);
    sh->h = (qp_random_h)pick(&r, QP_RANDOM_H_KINDS);
    sh->infeasible =
        pick(&r, 5) == 0 ? (qp_random_infeasible)(1 + pick(&r, 3)) : QP_RANDOM_FEASIBLE;
}

static int clampi(int v, int lo, int hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

/* make the shape consistent (and able to hold its kind of infeasibility) */
static void normalize(qp_random_shape *s)
{
    s->n = clampi(s->n, 1, 30);
    s->bounds = clampi(s->bounds, 0, 2);
    s->h = (qp_random_h)clampi((int)s->h, 0, QP_RANDOM_H_KINDS - 1);
    s->infeasible =
        (qp_random_infeasible)clampi((int)s->infeasible, 0, QP_RANDOM_INFEASIBLE_KINDS - 1);
    s->m_eq = clampi(s->m_eq, 0, s->n + 3);
    s->m_ineq = clampi(s->m_ineq, 0, 40);
    if (s->infeasible == QP_RANDOM_CONFLICTING_ROWS && s->m_eq < 2) s->m_eq = 2;
    if (s->infeasible == QP_RANDOM_CONFLICTING_ROWS && s->m_dep < 1) s->m_dep = 1;
    if (s->infeasible == QP_RANDOM_OPPOSED_ROWS && s->m_ineq < 2) s->m_ineq = 2;
    if (s->infeasible == QP_RANDOM_BEYOND_BOUNDS) {
        s->bounds = 2;
        if (s->m_eq < 1) s->m_eq = 1;
    }
    s->m_dep = clampi(s->m_dep, 0, s->m_eq > 0 ? s->m_eq - 1 : 0);
    if (s->m_eq - s->m_dep > s->n) /* at most n independent rows */
        s->m_dep = s->m_eq - s->n;
}

/* H of the requested kind into H (n x n), or NULL for the identity */
static const double *make_h(const qp_random_shape *sh, rng *r, double *H)
{
    const int n = sh->n;
    if (sh->h == QP_RANDOM_H_IDENTITY) return NULL;
    memset(H, 0, sizeof(double) * (size_t)n * n);
    if (sh->h == QP_RANDOM_H_DIAGONAL) {
        for (int j = 0; j < n; ++j)
            H[j + (size_t)j * n] = range(r, 0.2, 5.0);
        return H;
    }
    double *M = H + (size_t)n * n; /* scratch after H */
    for (int k = 0; k < n * n; ++k)
        M[k] = range(r, -1.0, 1.0);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j <= i; ++j) {
            double s = i == j ? 0.1 : 0.0;
            for (int k = 0; k < n; ++k)
                s += M[i + (size_t)k * n] * M[j + (size_t)k * n];
            H[i + (size_t)j * n] = H[j + (size_t)i * n] = s;
        }
    return H;
}

/* bounds around x0 (kind 1: some variables, one side or both; kind 2: all) */
static void make_bounds(const qp_random_shape *sh, rng *r, const double *x0, double *lb, double *ub)
{
    for (int j = 0; j < sh->n; ++j) {
        lb[j] = -INFINITY;
        ub[j] = INFINITY;
        int which = sh->bounds == 2 ? 3 : pick(r, 4); /* bit 0: lower, bit 1: upper */
        /* the optimum should sit on some bounds: a third of them touch x0 */
        if (which & 1) lb[j] = x0[j] - (pick(r, 3) == 0 ? 0.0 : range(r, 0.0, 1.0));
        if (which & 2) ub[j] = x0[j] + (pick(r, 3) == 0 ? 0.0 : range(r, 0.0, 1.0));
        if (sh->bounds == 2 && pick(r, 20) == 0) lb[j] = ub[j] = x0[j]; /* a fixed variable */
    }
}

/* Aeq: independent random rows, then dependent ones (duplicates, scaled
 * copies, combinations of earlier rows); beq = Aeq x0 for the independent rows
 * and the same combination of their beq for the dependent ones */
static void make_equalities(const qp_random_shape *sh, rng *r, const double *x0, double *Aeq,
                            double *beq, int beyond_bounds, const double *ub)
{
    const int n = sh->n, me = sh->m_eq, mind = me - sh->m_dep;
    for (int k = 0; k < mind; ++k) {
        double sc = pow(10.0, range(r, -1.0, 1.0)), s = 0.0;
        for (int j = 0; j < n; ++j) {
            double a = sc * range(r, -1.0, 1.0);
            if (beyond_bounds && k == 0) a = fabs(a) + 0.1 * sc;
            Aeq[k + (size_t)j * me] = a;
            s += a * x0[j];
        }
        beq[k] = s;
    }
    if (beyond_bounds) {
        /* row 0 >= 0 entrywise: at most sum a_j ub_j in the box; ask more */
        double cap = 0.0;
        for (int j = 0; j < n; ++j)
            cap += Aeq[(size_t)j * me] * ub[j];
        beq[0] = cap + 0.5 * (1.0 + fabs(cap));
    }
    for (int k = mind; k < me; ++k) {
        for (int j = 0; j < n; ++j)
            Aeq[k + (size_t)j * me] = 0.0;
        beq[k] = 0.0;
        int terms = pick(r, 2) == 0 ? 1 : 2 + pick(r, 2);
        for (int t = 0; t < terms; ++t) {
            int src = pick(r, k); /* any earlier row, itself dependent or not */
            double c = terms == 1 ? (pick(r, 2) ? 1.0 : range(r, -3.0, 3.0)) : range(r, -2.0, 2.0);
            for (int j = 0; j < n; ++j)
                Aeq[k + (size_t)j * me] += c * Aeq[src + (size_t)j * me];
            beq[k] += c * beq[src];
        }
    }
}

/* A and b: b = A x0 + slack (a third of the rows active at x0) */
static void make_inequalities(const qp_random_shape *sh, rng *r, const double *x0, double *A,
                              double *b)
{
    const int n = sh->n, mi = sh->m_ineq;
    for (int i = 0; i < mi; ++i) {
        double s = 0.0;
        for (int j = 0; j < n; ++j) {
            A[i + (size_t)j * mi] = range(r, -1.0, 1.0);
            s += A[i + (size_t)j * mi] * x0[j];
        }
        b[i] = s + (pick(r, 3) == 0 ? 0.0 : range(r, 0.0, 0.5));
    }
    if (sh->infeasible == QP_RANDOM_OPPOSED_ROWS) {
        /* a x <= t - d and -a x <= -(t + d): a x would need to be in [t + d, t - d] */
        double t = 0.0;
        for (int j = 0; j < n; ++j) {
            A[1 + (size_t)j * mi] = -A[(size_t)j * mi];
            t += A[(size_t)j * mi] * x0[j];
        }
        double d = 0.25 * (1.0 + fabs(t));
        b[0] = t - d;
        b[1] = -(t + d);
    }
}

int qp_random_build(const qp_random_shape *shape, uint64_t seed, qp_random_problem *q,
                    tlbf_error *err)
{
    memset(q, 0, sizeof *q);
    qp_random_shape sh = *shape;
    normalize(&sh);
    const int n = sh.n, me = sh.m_eq, mi = sh.m_ineq;
    size_t total =
        2 * (size_t)n * n + (size_t)n * 4 + (size_t)mi * (n + 1) + (size_t)me * (n + 1) + 8;
    q->storage = calloc(total, sizeof(double));
    if (!q->storage)
        return tlbf_error_set(err, TLBF_ENOMEM, "qp_random: out of memory (%zu doubles)", total);
    double *H = q->storage, *f = H + 2 * (size_t)n * n, *x0 = f + n, *lb = x0 + n, *ub = lb + n,
           *A = ub + n, *b = A + (size_t)mi * n, *Aeq = b + mi, *beq = Aeq + (size_t)me * n;
    rng r = {seed ^ 0xD1B54A32D192ED03ULL};
    for (int j = 0; j < n; ++j) {
        x0[j] = range(&r, -1.0, 1.0);
        f[j] = range(&r, -2.0, 2.0);
    }
    const double *Hp = make_h(&sh, &r, H);
    if (sh.bounds) make_bounds(&sh, &r, x0, lb, ub);
    make_equalities(&sh, &r, x0, Aeq, beq, sh.infeasible == QP_RANDOM_BEYOND_BOUNDS, ub);
    if (sh.infeasible == QP_RANDOM_CONFLICTING_ROWS) {
        int k = me - 1; /* a dependent row */
        beq[k] += 0.5 * (1.0 + fabs(beq[k]));
    }
    make_inequalities(&sh, &r, x0, A, b);
    q->shape = sh;
    q->expected_feasible = sh.infeasible == QP_RANDOM_FEASIBLE;
    tlbf_qp_problem p = {.n = n,
                         .m_ineq = mi,
                         .m_eq = me,
                         .H = Hp,
                         .ldh = n,
                         .f = f,
                         .A = mi ? A : NULL,
                         .lda = mi > 0 ? mi : 1,
                         .b = mi ? b : NULL,
                         .Aeq = me ? Aeq : NULL,
                         .ldaeq = me > 0 ? me : 1,
                         .beq = me ? beq : NULL,
                         .lb = sh.bounds ? lb : NULL,
                         .ub = sh.bounds ? ub : NULL};
    q->p = p;
    return 0;
}

void qp_random_free(qp_random_problem *q)
{
    if (!q) return;
    free(q->storage);
    memset(q, 0, sizeof *q);
}
