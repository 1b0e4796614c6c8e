/* cmd_qpbench.c - `tlbf qpbench`: accuracy and speed of the QP solvers on
 * generated effort QPs (static-optimization shape), all solvers in one run. */
#include "cli.h"
#include "tlbf_qpbench.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void help(void)
{
    printf(
        "usage: tlbf qpbench [--muscles 6,20,50,100] [--equalities 1,3,7,13] [--instances N]\n"
        "                    [--ipopt-instances M] [--seed S] [--no-plot] [--json] --out DIR\n\n"
        "Generates effort QPs (min ||a||^2 s.t. B^T a = tau, 0 <= a <= 1; typical, many active\n"
        "bounds, degenerate, badly scaled and infeasible instances) for every size (muscles x\n"
        "equalities, equalities < muscles) and solves each with the sphere method (exact and\n"
        "literal), the reference active-set solver and Ipopt (first M instances). Reports\n"
        "success rate (objective within 1e-9 of the reference and KKT residuals <= 1e-9),\n"
        "gaps, KKT residuals, bound violations, iterations, median and 95th-percentile time,\n"
        "and time ratios to Ipopt and to the reference measured in the same run.\n\n"
        "Writes DIR/qpbench.csv, qpbench.json, qpbench.md, qpbench_instances.csv and\n"
        "qpbench_time.svg/.png. Defaults: 200 instances (Ipopt 20), seed 1. Sizes with at least\n"
        "as many equalities as muscles are skipped; an error when no size is left.\n"
        "--json prints the summary as JSON on stdout instead of the table.\n");
}

static int parse_list(const char *opt, const char *text, int *out, int max, int *n)
{
    *n = 0;
    const char *s = text;
    while (*s) {
        char *end;
        long v = strtol(s, &end, 10);
        if (end == s || (*end && *end != ',') || v <= 0 || v > 100000) {
            tlbf_cli_error("%s: '%s' is not a comma-separated list of positive integers", opt,
                           text);
            return TLBF_EXIT_USAGE;
        }
        if (*n >= max) {
            tlbf_cli_error("%s: at most %d entries", opt, max);
            return TLBF_EXIT_USAGE;
        }
        out[(*n)++] = (int)v;
        s = *end ? end + 1 : end;
    }
    if (*n == 0) {
        tlbf_cli_error("%s: empty list", opt);
        return TLBF_EXIT_USAGE;
    }
    return 0;
}

int tlbf_cmd_qpbench(int argc, char **argv)
{
    tlbf_cli_option opts[] = {{"--muscles", 1, NULL},   {"--equalities", 1, NULL},
                              {"--instances", 1, NULL}, {"--ipopt-instances", 1, NULL},
                              {"--seed", 1, NULL},      {"--json", 0, NULL},
                              {"--out", 1, NULL},       {"--no-plot", 0, NULL}};
    const char *pos[1];
    int npos = 0, rc;
    if (tlbf_cli_begin(argc, argv, opts, 8, pos, 0, 0, &npos, help, NULL, &rc)) return rc;
    tlbf_qp_bench_config c;
    tlbf_qp_bench_config_default(&c);
    int muscles[64], eqs[64], nm, ne;
    if (opts[0].value) {
        if ((rc = parse_list("--muscles", opts[0].value, muscles, 64, &nm))) return rc;
        c.muscles = muscles;
        c.n_muscles = nm;
    }
    if (opts[1].value) {
        if ((rc = parse_list("--equalities", opts[1].value, eqs, 64, &ne))) return rc;
        c.equalities = eqs;
        c.n_equalities = ne;
    }
    long v;
    if (opts[2].value) {
        if ((rc = tlbf_cli_int("--instances", opts[2].value, &v))) return rc;
        if (v <= 0 || v > 1000000)
            return tlbf_cli_error("--instances must be in [1, 1000000]"), TLBF_EXIT_USAGE;
        c.instances = (int)v;
        if (c.ipopt_instances > c.instances) c.ipopt_instances = c.instances;
    }
    if (opts[3].value) {
        if ((rc = tlbf_cli_int("--ipopt-instances", opts[3].value, &v))) return rc;
        if (v < 0) return tlbf_cli_error("--ipopt-instances must be >= 0"), TLBF_EXIT_USAGE;
        c.ipopt_instances = (int)v;
    }
    if (opts[4].value) {
        if ((rc = tlbf_cli_int("--seed", opts[4].value, &v))) return rc;
        c.seed = (unsigned long)v;
    }
    if (!opts[6].value) {
        tlbf_cli_error("qpbench: --out DIR is required (see 'tlbf qpbench --help')");
        return TLBF_EXIT_USAGE;
    }
    c.out_dir = opts[6].value;
    c.write_plot = !opts[7].value;
    tlbf_error err = {0};
    tlbf_qp_bench_row *rows = NULL;
    int nr = 0;
    /* instruction counters (perf; callgrind under TLBF_BENCH_CALLGRIND=1), docs/benchmarks.md */
    tlbf_bench bench;
    if (tlbf_bench_open(&bench, "qpbench", tlbf_bench_mode_select(0, 0), &err))
        return tlbf_cli_report(&err);
    c.bench = &bench;
    rc = tlbf_qp_bench_run(&c, &rows, &nr, &err);
    const int in_cg = bench.mode == TLBF_BENCH_CALLGRIND;
    tlbf_bench_close(&bench);
    if (rc) return tlbf_cli_report(&err);
    if (opts[5].value) {
        char path[4096];
        snprintf(path, sizeof path, "%s/qpbench.json", c.out_dir);
        FILE *f = fopen(path, "r");
        if (f) {
            char buf[4096];
            size_t got;
            while ((got = fread(buf, 1, sizeof buf, f)) > 0)
                fwrite(buf, 1, got, stdout);
            fclose(f);
        }
    } else {
        printf("%8s %4s %-16s %9s %9s %9s %9s %7s %10s %10s %9s %9s %12s %9s\n", "muscles", "eq",
               "solver", "success", "worst_gap", "worst_kkt", "infeas", "med_it", "median_us",
               "p95_us", "x_ipopt", "x_ref", "ins/solve", "ins x_ref");
        for (int k = 0; k < nr; ++k) {
            const tlbf_qp_bench_row *r = &rows[k];
            char succ[32], inf[32], n1[32], n2[32];
            snprintf(succ, sizeof succ, "%d/%d", r->n_success, r->n_feasible);
            snprintf(inf, sizeof inf, "%d/%d", r->n_infeasible_ok, r->n_infeasible);
            printf("%8d %4d %-16s %9s %9.1e %9.1e %9s %7.0f %10.2f %10.2f %9.3g %9.3g %12s %9s\n",
                   r->muscles, r->equalities, r->label, succ, r->worst_gap, r->worst_kkt, inf,
                   r->median_iterations, r->median_time_us, r->p95_time_us, r->ratio_to_ipopt,
                   r->ratio_to_reference,
                   tlbf_bench_fmt_count(n1,
                                        in_cg ? r->callgrind_instructions : r->median_instructions),
                   tlbf_bench_fmt_ratio(n2,
                                        in_cg ? r->callgrind_ratio_to_reference
                                              : r->instruction_ratio_to_reference));
        }
        printf(
            "\nx_ipopt, x_ref: median time / median time of Ipopt or of the reference active-set\n"
            "solver on the same instances (below 1 = faster); ins/solve, ins x_ref: the same in\n"
            "instructions (n/a where the CPU's counters are not available). Files in %s\n",
            c.out_dir);
    }
    free(rows);
    return TLBF_EXIT_OK;
}
