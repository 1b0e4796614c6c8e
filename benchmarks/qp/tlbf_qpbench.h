/* tlbf_qpbench.h - the effort-QP instance generator and the QP benchmark
 * runner (`tlbf qpbench`, `tlbf demo`'s QP step, build/bench_qp). They live
 * beside the benchmarks, not in core/qp, so the solver library links no
 * timers and no plotting. */
#ifndef TLBF_QPBENCH_H
#define TLBF_QPBENCH_H

#include "tlbf_bench.h"
#include "tlbf_qp.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------- benchmark */

/* Instance families of the effort-QP generator (static optimization shape:
 * minimize ||a||^2 s.t. B^T a = tau, 0 <= a <= 1). */
typedef enum tlbf_qp_family {
    TLBF_QPF_TYPICAL = 0,  /* moderate tau: few active bounds */
    TLBF_QPF_ACTIVE,       /* large tau: many activations at 0 or 1 */
    TLBF_QPF_DEGENERATE,   /* duplicate and zero columns of B */
    TLBF_QPF_BADLY_SCALED, /* strengths and DOF scales spread over decades */
    TLBF_QPF_INFEASIBLE,   /* tau beyond the muscles' capacity */
    TLBF_QPF_COUNT
} tlbf_qp_family;

const char *tlbf_qp_family_name(tlbf_qp_family f);

/* A generated effort QP: n = muscles variables, m_eq = dofs equalities,
 * H = identity, f = 0, bounds [0, 1]. Owns its arrays. */
typedef struct tlbf_qp_effort {
    tlbf_qp_problem p;
    tlbf_qp_family family;
    int expected_feasible; /* 1 by construction, 0 infeasible by construction,
                                -1 unknown */
    double *storage;
} tlbf_qp_effort;

/* Generate instance `index` of a family deterministically from seed. */
int tlbf_qp_effort_generate(tlbf_qp_effort *e, int muscles, int dofs, tlbf_qp_family family,
                            unsigned long seed, tlbf_error *err);
void tlbf_qp_effort_free(tlbf_qp_effort *e);

typedef struct tlbf_qp_bench_config {
    const int *muscles; /* sizes to run */
    int n_muscles;
    const int *equalities;
    int n_equalities;
    int instances;       /* instances per size (all solvers but Ipopt) */
    int ipopt_instances; /* the first ones of these are also solved by Ipopt */
    unsigned long seed;
    const char *out_dir; /* CSV, JSON, Markdown, SVG written here */
    int write_plot;      /* 1: time-vs-size plot through PLplot */
    tlbf_bench *bench;   /* instruction counters (perf; callgrind in callgrind
                                 mode: one solve per instance, solver by solver);
                                 NULL: times only */
} tlbf_qp_bench_config;

void tlbf_qp_bench_config_default(tlbf_qp_bench_config *c);

/* Summary of one solver at one size (also written to the files). */
typedef struct tlbf_qp_bench_row {
    int muscles, equalities;
    tlbf_qp_solver solver;
    char label[32];      /* "sphere", "sphere-converged", "sphere-literal",
                                   "active-set", "ipopt" */
    int n_run;           /* instances this solver ran */
    int n_feasible;      /* of them, feasible per the reference */
    int n_success;       /* feasible, status optimal, gap and KKT <= 1e-9 */
    int n_infeasible_ok; /* infeasible per reference and reported infeasible */
    int n_infeasible;    /* infeasible per reference */
    double success_rate; /* n_success / n_feasible */
    double worst_gap;    /* max relative objective gap to the reference (feasible) */
    double median_gap;
    double worst_kkt; /* max of the KKT residual maxima (feasible) */
    double worst_bound_violation;
    double median_iterations;
    double median_polish_iterations; /* sphere: active-set polish iterations */
    double median_time_us, p95_time_us;
    double median_instructions;    /* perf, per solve (NAN: not counted) */
    double callgrind_instructions; /* mean per solve, callgrind mode */
    double instruction_ratio_to_ipopt, instruction_ratio_to_reference; /* perf, same instances */
    double callgrind_ratio_to_ipopt, callgrind_ratio_to_reference;
    double ratio_to_ipopt;     /* median time / Ipopt's median time, same instances */
    double ratio_to_reference; /* median time / active-set median time, same instances */
    double raw_worst_gap;      /* sphere: worst gap of the point before polish */
    double raw_median_gap;
    double polished_fraction; /* sphere: fraction returned by the polish */
    double trivial_fraction;  /* sphere: fraction solved by the trivial check */
} tlbf_qp_bench_row;

/* Run the benchmark; rows (malloc'd, *n_rows) are returned for the caller to
 * print; files written to out_dir: qpbench.csv, qpbench.json, qpbench.md,
 * qpbench_instances.csv, qpbench_time.svg (if write_plot). */
int tlbf_qp_bench_run(const tlbf_qp_bench_config *c, tlbf_qp_bench_row **rows, int *n_rows,
                      tlbf_error *err);

#ifdef __cplusplus
}
#endif
#endif
