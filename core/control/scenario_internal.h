/* scenario_internal.h - private to core/control: one variant's run of a
 * scenario, shared by scenario.c (the driver: samples, simulation, results),
 * scenario_prepare.c (resolving and checking a variant before it runs),
 * scenario_law.c (the control law at a state) and scenario_output.c (.sto
 * writers, plots, summary). docs/control.md describes the format and the
 * driver. */
#ifndef TLBF_SCENARIO_INTERNAL_H
#define TLBF_SCENARIO_INTERNAL_H

#include "tlbf_control.h"
#include "tlbf_io.h"

typedef struct scenario_run {
    const tlbf_scenario *sc;
    const char *variant;
    const char *vlabel; /* variant name for files and messages */
    tlbf_model_desc desc;
    int have_desc;
    tlbf_system *sys;
    tlbf_state *st;
    tlbf_task_stack stack;
    tlbf_control *ctl;
    tlbf_control_buffers buf;
    int n, mc, k, np, n_desc;
    int *pidx;
    int *row_task;    /* k: task of each row */
    char **row_names; /* k */
    double *kp, *kv, *goal, *x0, *e0, *e0dot;
    double *xd, *xd_dot, *xd_ddot, *e, *edot, *fstar;
    double *Rgoal, *R0, *theta; /* 9 / 9 / 3 per orientation task (task order) */
    int *rot_of_task;           /* n_tasks: index among orientation tasks, -1 */
    double *q, *u, *q0, *tau0, *tau_hold, *udot, *lambda_fd, *phi, *qd, *ud, *Phi_check;
    double *task_row;  /* 4 k + 1: one row of the _task.sto file */
    double *lambda_d;  /* mc, commanded multipliers, or NULL */
    int *lambda_d_set; /* mc: 1 where commanded */
    int zoh;
    double max_passive, max_tau;
    long n_control;
    int cb_rc;
    tlbf_error cb_err;
    double task_bound, constraint_bound;
} scenario_run;

typedef struct scenario_writers {
    int open;
    tlbf_sto_writer q, u, task, tau, lambda, checks;
    int have_lambda;
} scenario_writers;

/* scenario_prepare.c: build variant vi's system and resolve and check
 * everything in the scenario (messages name the file and the variant). */
int tlbf_scn_prepare(scenario_run *r, const tlbf_scenario *sc, int vi, tlbf_error *err);
void tlbf_scn_run_free(scenario_run *r);

/* scenario_law.c */
void tlbf_scn_rot_exp(const double v[3], double R[9]);
/* The control law on st (tlbf_control_eval, errors, f*, tau0, the law). */
int tlbf_scn_control_at(scenario_run *r, tlbf_state *st, tlbf_error *err);

/* scenario_output.c */
int tlbf_scn_writers_open(scenario_writers *w, scenario_run *r, const char *dir, tlbf_error *err);
void tlbf_scn_writers_close(scenario_writers *w);
int tlbf_scn_plots_variant(const scenario_run *r, const tlbf_variant_result *vr, const char *dir,
                           tlbf_error *err);
int tlbf_scn_plot_figure(const tlbf_scenario *sc, scenario_run *runs,
                         const tlbf_scenario_result *res, const char *dir, tlbf_error *err);
int tlbf_scn_write_summary(const tlbf_scenario *sc, const tlbf_scenario_result *res,
                           const char *dir, tlbf_error *err);
int tlbf_scn_make_dir(const char *dir, tlbf_error *err);

#endif
