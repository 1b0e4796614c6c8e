/* bench_qp.c - the full QP solver benchmark (issue 4): every size of
 * tlbf_qp_bench_config_default (muscles 6, 20, 50, 100 x equalities 1, 3, 7,
 * 13, 200 instances each, Ipopt on the first 20), all solvers in one run.
 * Same engine as `tlbf qpbench`; usage: bench_qp [OUT_DIR] (default ./qpbench). */
#include "tlbf_qpbench.h"

#include <stdio.h>
#include <stdlib.h>

int main(int argc, char **argv)
{
    tlbf_qp_bench_config c;
    tlbf_qp_bench_config_default(&c);
    c.out_dir = argc > 1 ? argv[1] : "qpbench";
    tlbf_error err = {0};
    tlbf_qp_bench_row *rows = NULL;
    int nr = 0;
    if (tlbf_qp_bench_run(&c, &rows, &nr, &err)) {
        fprintf(stderr, "bench_qp: error: %s\n", err.message);
        return 1;
    }
    printf("%8s %4s %-16s %9s %9s %9s %7s %10s %10s %9s %9s\n", "muscles", "eq", "solver",
           "success", "worst_gap", "worst_kkt", "med_it", "median_us", "p95_us", "x_ipopt",
           "x_ref");
    for (int k = 0; k < nr; ++k) {
        const tlbf_qp_bench_row *r = &rows[k];
        char succ[32];
        snprintf(succ, sizeof succ, "%d/%d", r->n_success, r->n_feasible);
        printf("%8d %4d %-16s %9s %9.1e %9.1e %7.0f %10.2f %10.2f %9.3g %9.3g\n", r->muscles,
               r->equalities, r->label, succ, r->worst_gap, r->worst_kkt,
               r->median_iterations, r->median_time_us, r->p95_time_us, r->ratio_to_ipopt,
               r->ratio_to_reference);
    }
    printf("\nfiles in %s (qpbench.csv/.json/.md, qpbench_instances.csv, qpbench_time.svg/.png)\n",
           c.out_dir);
    free(rows);
    return 0;
}
