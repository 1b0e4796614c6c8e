/* qp_random.h - seeded random QPs of every shape, feasible or infeasible by
 * construction, for the property test in tests/test_qp.c and for fuzz
 * targets (which may fill a qp_random_shape from their input bytes and call
 * qp_random_build). Needs only tlbf_qp.h; the numbers come from a private
 * splitmix64 stream, so a seed gives the same problem on every machine. */
#ifndef QP_RANDOM_H
#define QP_RANDOM_H

#include "tlbf_qp.h"

#include <stdint.h>

typedef enum qp_random_h {
    QP_RANDOM_H_IDENTITY = 0, /* H = NULL */
    QP_RANDOM_H_DIAGONAL,     /* dense storage, diagonal entries in [0.2, 5] */
    QP_RANDOM_H_DENSE,        /* M M^T + 0.1 I */
    QP_RANDOM_H_KINDS
} qp_random_h;

typedef enum qp_random_infeasible {
    QP_RANDOM_FEASIBLE = 0,
    QP_RANDOM_CONFLICTING_ROWS, /* a dependent equality row whose beq is off */
    QP_RANDOM_OPPOSED_ROWS,     /* a x <= b1 and -a x <= b2 with b1 < -b2 */
    QP_RANDOM_BEYOND_BOUNDS,    /* an equality asking more than the box gives */
    QP_RANDOM_INFEASIBLE_KINDS
} qp_random_infeasible;

typedef struct qp_random_shape {
    int n;      /* 1..30 */
    int m_eq;   /* rows of Aeq, 0..n + 3 (independent ones: at most n) */
    int m_dep;  /* of them: combinations or duplicates of earlier rows */
    int m_ineq; /* rows of A */
    int bounds; /* 0 none, 1 some variables, 2 every variable (finite box) */
    qp_random_h h;
    qp_random_infeasible infeasible;
} qp_random_shape;

typedef struct qp_random_problem {
    qp_random_shape shape;
    tlbf_qp_problem p;
    int expected_feasible; /* 1 or 0, by construction */
    double *storage;
} qp_random_problem;

/* A shape drawn from seed (every field in its range; infeasible about 1 time
 * in 5). */
void qp_random_shape_from_seed(uint64_t seed, qp_random_shape *shape);

/* Build the problem of shape (fields clamped to their ranges) from seed.
 * Returns 0, or TLBF_ENOMEM (err filled). */
int qp_random_build(const qp_random_shape *shape, uint64_t seed, qp_random_problem *q,
                    tlbf_error *err);
void qp_random_free(qp_random_problem *q);

#endif
