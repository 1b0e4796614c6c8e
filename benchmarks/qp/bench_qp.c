/* bench_qp.c - the full QP solver benchmark: every size of
 * tlbf_qp_bench_config_default (muscles 6, 20, 50, 100 x equalities 1, 3, 7,
 * 13, 200 instances each, Ipopt on the first 20), all solvers in one run,
 * with time and instructions per QP solve and their ratios to the reference
 * solver on the same instances (docs/benchmarks.md).
 * Same engine as `tlbf qpbench`.
 *
 *   bench_qp [OUT_DIR] [--out DIR] [--instances N] [--ipopt-instances M] [--quick] [--callgrind]
 *
 * Files: OUT_DIR/qpbench.{csv,json,md}, qpbench_instances.csv, the plot, and
 * the record OUT_DIR/bench_qp.json (default ./qpbench). Callgrind mode: sizes
 * 6, 20, 50 x 1, 7 (those with fewer equalities than muscles), 10 instances
 * (Ipopt 3), one solve each, no plot; quick: 6, 20 x 1, 3, 10 instances
 * (Ipopt 2). */
#include "tlbf_qpbench.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int fail(const tlbf_error *err)
{
    fprintf(stderr, "bench_qp: error: %s\n", err->message);
    return 1;
}

static int parse(int argc, char **argv, tlbf_qp_bench_config *c, int *quick, int *cg)
{
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--out") && i + 1 < argc)
            c->out_dir = argv[++i];
        else if (!strcmp(argv[i], "--instances") && i + 1 < argc)
            c->instances = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--ipopt-instances") && i + 1 < argc)
            c->ipopt_instances = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--quick"))
            *quick = 1;
        else if (!strcmp(argv[i], "--callgrind"))
            *cg = 1;
        else if (argv[i][0] != '-')
            c->out_dir = argv[i];
        else {
            int help = !strcmp(argv[i], "--help");
            fprintf(help ? stdout : stderr,
                    "usage: bench_qp [OUT_DIR] [--out DIR] [--instances N] "
                    "[--ipopt-instances M] [--quick] [--callgrind]\n");
            return help ? 0 : 2;
        }
    }
    return -1;
}

/* one figure per solver and size; ratios are the same-instance ones */
static int record(tlbf_bench *b, const tlbf_qp_bench_row *rows, int nr, tlbf_error *err)
{
    for (int k = 0; k < nr; ++k) {
        const tlbf_qp_bench_row *r = &rows[k];
        char name[96], peer[96];
        snprintf(name, sizeof name, "qp/%dx%d/%s", r->muscles, r->equalities, r->label);
        snprintf(peer, sizeof peer, "qp/%dx%d/active-set", r->muscles, r->equalities);
        tlbf_bench_figure f;
        tlbf_bench_figure_init(&f, name, "QP solve");
        f.ops = r->n_run;
        f.median_us = r->median_time_us;
        f.p95_us = r->p95_time_us;
        f.perf_instructions = r->median_instructions;
        f.callgrind_instructions = r->callgrind_instructions;
        if (r->solver != TLBF_QP_ACTIVE_SET) {
            f.peer = peer;
            f.time_ratio = r->ratio_to_reference;
            f.perf_ratio = r->instruction_ratio_to_reference;
            f.callgrind_ratio = r->callgrind_ratio_to_reference;
        }
        if (tlbf_bench_add(b, &f, err)) return -1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    tlbf_qp_bench_config c;
    tlbf_qp_bench_config_default(&c);
    c.out_dir = "qpbench";
    int quick = 0, cg = 0;
    int prc = parse(argc, argv, &c, &quick, &cg);
    if (prc >= 0) return prc;
    tlbf_error err = {0};
    tlbf_bench b;
    if (tlbf_bench_open(&b, "bench_qp", tlbf_bench_mode_select(cg, quick), &err)) return fail(&err);
    /* reduced sizes: callgrind runs about 100 times slower than the CPU */
    static const int cg_muscles[] = {6, 20, 50}, cg_eq[] = {1, 7}, q_eq[] = {1, 3};
    if (b.mode != TLBF_BENCH_TIMING) {
        const int q = b.mode == TLBF_BENCH_QUICK;
        c.muscles = cg_muscles;
        c.n_muscles = q ? 2 : 3;
        c.equalities = q ? q_eq : cg_eq;
        c.n_equalities = 2;
        c.instances = 10;
        c.ipopt_instances = q ? 2 : 3;
        c.write_plot = 0;
    }
    c.bench = &b;
    tlbf_qp_bench_row *rows = NULL;
    int nr = 0;
    if (tlbf_qp_bench_run(&c, &rows, &nr, &err)) return fail(&err);
    printf("instructions per solve: perf %s; callgrind %s\n", b.perf_status, b.callgrind_status);
    printf("%8s %4s %-16s %9s %9s %9s %7s %10s %10s %9s %9s %12s %9s\n", "muscles", "eq", "solver",
           "success", "worst_gap", "worst_kkt", "med_it", "median_us", "p95_us", "x_ipopt", "x_ref",
           "ins/solve", "ins x_ref");
    const int in_cg = b.mode == TLBF_BENCH_CALLGRIND;
    for (int k = 0; k < nr; ++k) {
        const tlbf_qp_bench_row *r = &rows[k];
        char succ[32], n1[32], n2[32];
        snprintf(succ, sizeof succ, "%d/%d", r->n_success, r->n_feasible);
        printf(
            "%8d %4d %-16s %9s %9.1e %9.1e %7.0f %10.2f %10.2f %9.3g %9.3g %12s %9s\n", r->muscles,
            r->equalities, r->label, succ, r->worst_gap, r->worst_kkt, r->median_iterations,
            r->median_time_us, r->p95_time_us, r->ratio_to_ipopt, r->ratio_to_reference,
            tlbf_bench_fmt_count(n1, in_cg ? r->callgrind_instructions : r->median_instructions),
            tlbf_bench_fmt_ratio(
                n2, in_cg ? r->callgrind_ratio_to_reference : r->instruction_ratio_to_reference));
    }
    json_t *par = tlbf_bench_parameters(&b);
    json_t *ms = json_array(), *es = json_array();
    for (int i = 0; i < c.n_muscles; ++i)
        json_array_append_new(ms, json_integer(c.muscles[i]));
    for (int i = 0; i < c.n_equalities; ++i)
        json_array_append_new(es, json_integer(c.equalities[i]));
    json_object_set_new(par, "muscles", ms);
    json_object_set_new(par, "equalities", es);
    json_object_set_new(par, "instances", json_integer(c.instances));
    json_object_set_new(par, "ipopt_instances", json_integer(c.ipopt_instances));
    json_object_set_new(par, "seed", json_integer((json_int_t)c.seed));
    if (record(&b, rows, nr, &err) || tlbf_bench_write(&b, c.out_dir, &err)) return fail(&err);
    printf("\nfiles in %s (bench_qp.json, qpbench.csv/.json/.md, qpbench_instances.csv%s)\n",
           c.out_dir, c.write_plot ? ", qpbench_time.svg/.png" : "");
    free(rows);
    tlbf_bench_close(&b);
    return 0;
}
