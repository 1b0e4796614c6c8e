/* cmd_qpsolve.c - `tlbf qpsolve PROBLEM.json`: solve one QP given in JSON
 * (quadprog names) and print x, status, objective, multipliers and the KKT
 * certificate. */
#include "cli.h"
#include "tlbf_qp.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void help(void)
{
    printf(
        "usage: tlbf qpsolve PROBLEM.json [--solver sphere|sphere-literal|ipopt|active-set]\n"
        "                    [--json] [--tol T] [--max-iter N] [--reserve-weight W]\n\n"
        "Solves  min 1/2 x'Hx + f'x  s.t.  A x <= b, Aeq x = beq, lb <= x <= ub.\n"
        "PROBLEM.json has the keys H, f, A, b, Aeq, beq, lb, ub (matrices as arrays of rows;\n"
        "H omitted = identity; a bound may be null or \"inf\"/\"-inf\"). See docs/qp.md.\n\n"
        "Multipliers follow quadprog: lambda >= 0 for A x <= b and the bounds, and\n"
        "H x + f + A'l_ineq + Aeq'l_eq - l_lower + l_upper = 0.\n\n"
        "--solver          default sphere (exact equalities, active-set polish)\n"
        "--json            print {x, status, objective, iterations, kkt{stationarity, primal,\n"
        "                  dual, complementarity} (relative), kkt_absolute{...}, lambda{ineq,\n"
        "                  eq, lower, upper}, ...}; a non-finite number is written null\n"
        "--tol, --max-iter solver tolerance and iteration limit (0 = the solver's default)\n"
        "--reserve-weight  if the QP is infeasible, solve it again with reserve actuators on\n"
        "                  the equalities (min ... + W/2 ||r||^2, Aeq x + r = beq) and report\n"
        "                  that solution and r\n"
        "Status: optimal (the solver's stop and the KKT certificate agree), infeasible,\n"
        "iteration_limit, numerical_failure, inaccurate (stopped as optimal, certificate\n"
        "fails). Dependent equality rows are allowed; conflicting ones are named.\n"
        "Exit status: 0 optimal (or solved with reserves), 1 infeasible / failure / bad input.\n");
}

/* a JSON number, or null: JSON has no NaN or Inf */
static void print_num_json(const char *fmt, double v)
{
    if (isfinite(v))
        printf(fmt, v);
    else
        printf("null");
}

static void print_vec_json(const char *key, const double *v, int n, int last)
{
    printf("\"%s\": [", key);
    for (int i = 0; i < n; ++i) {
        if (i) printf(", ");
        print_num_json("%.17g", v[i]);
    }
    printf("]%s", last ? "" : ", ");
}

/* "kkt" (relative residuals, docs/qp.md) or "kkt_absolute" */
static void print_kkt_json(const char *key, double st, double pr, double du, double co)
{
    const char *names[4] = {"stationarity", "primal", "dual", "complementarity"};
    const double v[4] = {st, pr, du, co};
    printf("\"%s\": {", key);
    for (int i = 0; i < 4; ++i) {
        printf("%s\"%s\": ", i ? ", " : "", names[i]);
        print_num_json("%.3e", v[i]);
    }
    printf("}, ");
}

static void print_vec_text(const char *name, const double *v, int n)
{
    printf("%-13s", name);
    for (int i = 0; i < n; ++i)
        printf(" %.10g", v[i]);
    printf("\n");
}

static void print_solution(const char *solver, const tlbf_qp_problem *p, const tlbf_qp_solution *s,
                           int json, const double *reserves, int n_res)
{
    int n = n_res ? p->n - n_res : p->n;
    if (json) {
        printf("{\"solver\": \"%s\", \"status\": \"%s\", \"objective\": ", solver,
               tlbf_qp_status_name(s->status));
        print_num_json("%.17g", s->objective);
        printf(", \"iterations\": %d, ", s->iterations);
        print_vec_json("x", s->x, n, 0);
        print_kkt_json("kkt", s->kkt.stationarity, s->kkt.primal, s->kkt.dual,
                       s->kkt.complementarity);
        print_kkt_json("kkt_absolute", s->kkt.abs_stationarity, s->kkt.abs_primal, s->kkt.abs_dual,
                       s->kkt.abs_complementarity);
        printf("\"lambda\": {");
        print_vec_json("ineq", s->lambda_ineq, p->m_ineq, 0);
        print_vec_json("eq", s->lambda_eq, p->m_eq, 0);
        print_vec_json("lower", s->lambda_lower, n, 0);
        print_vec_json("upper", s->lambda_upper, n, 1);
        printf("}, \"polished\": %s, \"trivial\": %s", s->polished ? "true" : "false",
               s->trivial ? "true" : "false");
        if (reserves) {
            printf(", ");
            print_vec_json("reserves", reserves, n_res, 1);
        }
        printf("}\n");
        return;
    }
    printf("solver       %s\nstatus       %s\nobjective    %.15g\niterations   %d", solver,
           tlbf_qp_status_name(s->status), s->objective, s->iterations);
    if (s->polish_iterations) printf(" (+%d polish)", s->polish_iterations);
    printf("\n");
    print_vec_text("x", s->x, n);
    if (reserves) print_vec_text("reserves", reserves, n_res);
    if (p->m_ineq) print_vec_text("lambda_ineq", s->lambda_ineq, p->m_ineq);
    if (p->m_eq) print_vec_text("lambda_eq", s->lambda_eq, p->m_eq);
    print_vec_text("lambda_lower", s->lambda_lower, n);
    print_vec_text("lambda_upper", s->lambda_upper, n);
    printf("kkt          stationarity %.2e  primal %.2e  dual %.2e  complementarity %.2e\n",
           s->kkt.stationarity, s->kkt.primal, s->kkt.dual, s->kkt.complementarity);
    printf("kkt (abs)    stationarity %.2e  primal %.2e  dual %.2e  complementarity %.2e\n",
           s->kkt.abs_stationarity, s->kkt.abs_primal, s->kkt.abs_dual, s->kkt.abs_complementarity);
}

int tlbf_cmd_qpsolve(int argc, char **argv)
{
    tlbf_cli_option opts[] = {{"--solver", 1, NULL},
                              {"--json", 0, NULL},
                              {"--tol", 1, NULL},
                              {"--max-iter", 1, NULL},
                              {"--reserve-weight", 1, NULL}};
    const char *pos[1];
    int npos = 0, rc;
    if (tlbf_cli_begin(argc, argv, opts, 5, pos, 1, 1, &npos, help,
                       "qpsolve: give one PROBLEM.json (see 'tlbf qpsolve --help')", &rc))
        return rc;
    tlbf_error err = {0};
    tlbf_qp_solver solver = TLBF_QP_SPHERE;
    if (opts[0].value && tlbf_qp_solver_from_name(opts[0].value, &solver, &err)) {
        tlbf_cli_report(&err);
        return TLBF_EXIT_USAGE;
    }
    tlbf_qp_options o;
    tlbf_qp_options_default(&o);
    double d;
    long l;
    if (opts[2].value) {
        if ((rc = tlbf_cli_double("--tol", opts[2].value, &d))) return rc;
        o.tol = d;
    }
    if (opts[3].value) {
        if ((rc = tlbf_cli_int("--max-iter", opts[3].value, &l))) return rc;
        if (l < 0 || l > 100000000)
            return tlbf_cli_error("--max-iter must be in [0, 1e8]"), TLBF_EXIT_USAGE;
        o.max_iter = (int)l;
    }
    double weight = 0.0;
    if (opts[4].value) {
        if ((rc = tlbf_cli_double("--reserve-weight", opts[4].value, &weight))) return rc;
        if (!(weight > 0))
            return tlbf_cli_error("--reserve-weight must be positive"), TLBF_EXIT_USAGE;
    }
    tlbf_qp_owned prob;
    if (tlbf_qp_read_json(pos[0], &prob, &err)) return tlbf_cli_report(&err);
    tlbf_qp_solution s;
    if (tlbf_qp_solution_alloc(&s, prob.p.n, prob.p.m_ineq, prob.p.m_eq, &err)) {
        tlbf_qp_owned_free(&prob);
        return tlbf_cli_report(&err);
    }
    const int json = opts[1].value != NULL;
    rc = tlbf_qp_solve_once(solver, &prob.p, &o, &s, &err);
    int exit_code = TLBF_EXIT_OK;
    if (rc == TLBF_EINVAL) {
        /* bad input found by the solver (H not positive definite, sizes) */
        exit_code = tlbf_cli_error("%s: %s", pos[0], err.message);
    } else if (rc == TLBF_EINFEASIBLE && weight > 0 && prob.p.m_eq > 0) {
        tlbf_cli_note("%s: infeasible; solving with reserve actuators on the %d equalities "
                      "(weight %g)",
                      pos[0], prob.p.m_eq, weight);
        size_t ns = tlbf_qp_reserve_storage(&prob.p);
        double *st = malloc(sizeof(double) * ns);
        tlbf_qp_problem rp;
        tlbf_qp_solution rs;
        if (!st || tlbf_qp_reserve_problem(&prob.p, weight, &rp, st, &err) ||
            tlbf_qp_solution_alloc(&rs, rp.n, rp.m_ineq, rp.m_eq, &err)) {
            exit_code = tlbf_cli_report(&err);
        } else {
            int rc2 = tlbf_qp_solve_once(solver, &rp, &o, &rs, &err);
            print_solution(tlbf_qp_solver_name(solver), &rp, &rs, json, rs.x + prob.p.n,
                           prob.p.m_eq);
            if (rc2) exit_code = tlbf_cli_report(&err);
            tlbf_qp_solution_free(&rs);
        }
        free(st);
    } else {
        print_solution(tlbf_qp_solver_name(solver), &prob.p, &s, json, NULL, 0);
        if (rc) exit_code = tlbf_cli_error("%s: %s", pos[0], err.message);
    }
    tlbf_qp_solution_free(&s);
    tlbf_qp_owned_free(&prob);
    return exit_code;
}
