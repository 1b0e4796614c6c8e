/* scenario_internal.h - private to core/control: one variant's run of a
 * scenario, shared by scenario.c (the driver: samples, simulation, results),
 * scenario_prepare.c (resolving and checking a variant before it runs),
 * scenario_law.c (the control law at a state) and scenario_output.c (.sto
 * writers, plots, summary). docs/control.md describes the format and the
 * driver. */
#ifndef TLBF_SCENARIO_INTERNAL_H
#define TLBF_SCENARIO_INTERNAL_H

#include "tlbf_analysis.h"
#include "tlbf_control.h"
#include "tlbf_io.h"

/* Muscle actuation of a run (scenario_muscles.c; docs/control.md, "Muscle
 * actuation"): the activation QP of (45) at every control evaluation. */
typedef struct scenario_muscles {
    tlbf_muscle_set *set;
    tlbf_effort *eff;
    int r, n_tq, n_res;                /* muscles, torque actuators, reserves */
    int *act_coord;                    /* n_tq + n_res: system coordinate of each actuator */
    double *act_force;                 /* n_tq + n_res: optimal force */
    double *G, *rhs, *w;               /* k x n, k, n: the rows of (45) */
    double *cmd, *a, *x;               /* r: the QP's activations, r: applied, n_tq + n_res */
    double *held;                      /* r: the command held since the last tick */
    double *tau, *udot, *lambda, *phi; /* n, n, mc, mc */
    double *qrow;                      /* 8 + n_tq + n_res: a row of the _qp file */
    double *arow;                      /* 2 r: a row of the _activations file */
    /* activation dynamics between ticks (control rate): state at the last tick */
    double tick, next_tick;
    int started;
    /* the last evaluation */
    tlbf_effort_result last;
    int last_rc, reserve_used;
    double t_last;
    /* over every control evaluation */
    long solves, infeasible, reserve_steps, unmet;
    double muscle_resid; /* the muscles' residual of (45) at the last evaluation */
    long unsolved;       /* evaluations with a muscle left out (unsolved path) */
    double unsolved_t;   /* the first */
    int unsolved_muscle;
    double first_bad_t, last_bad_t, max_resid, max_resid_t, max_reserve;
    /* series at the samples, for the plots */
    int ns, cap_t, cap_a, cap_s;
    double *st, *sa, *sres; /* ns, ns x r, ns */
} scenario_muscles;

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
    scenario_muscles *mus; /* NULL: ideal joint torques */
} scenario_run;

typedef struct scenario_writers {
    int open;
    tlbf_sto_writer q, u, task, tau, lambda, checks;
    int have_lambda;
    tlbf_sto_writer activations, qp; /* muscle actuation */
    int have_muscles;
} scenario_writers;

/* scenario_prepare.c: build variant vi's system and resolve and check
 * everything in the scenario (messages name the file and the variant). */
int tlbf_scn_prepare(scenario_run *r, const tlbf_scenario *sc, int vi, tlbf_error *err);
void tlbf_scn_run_free(scenario_run *r);

/* scenario_law.c */
void tlbf_scn_rot_exp(const double v[3], double R[9]);
/* The control law on st (tlbf_control_eval, errors, f*, tau0, the law). */
int tlbf_scn_control_at(scenario_run *r, tlbf_state *st, tlbf_error *err);

/* scenario_muscles.c: create the muscle set and the activation QP of a run
 * with "actuation": "muscles" (nothing otherwise); free it. */
int tlbf_scn_muscles_prepare(scenario_run *r, tlbf_error *err);
void tlbf_scn_muscles_free(scenario_run *r);
/* After the torque law at st: the activations of (45), the muscle
 * generalized force into r->ctl->tau and its multipliers into
 * r->ctl->lambda. */
int tlbf_scn_muscles_law(scenario_run *r, tlbf_state *st, tlbf_error *err);
/* At an output sample (after the law at st; tau the applied generalized
 * force): the checks where the QP was feasible, the rows of the
 * _activations and _qp files, the statistics into vr. */
int tlbf_scn_muscles_sample(scenario_run *r, tlbf_state *st, const double *tau,
                            tlbf_variant_result *vr, scenario_writers *w, tlbf_error *err);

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
