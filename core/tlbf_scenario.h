/* tlbf_scenario.h - closed-loop task-control scenarios (docs/control.md):
 * a JSON file names a model and its variants, the passive coordinates, the
 * initial state, a stack of tasks with goals (or minimum-jerk trajectories)
 * and gains, the duration, the integrator accuracy, the control rate and the
 * outputs. tlbf_scenario_run validates every variant first (names, ranges,
 * gains, rank of J Theta at the initial state), then simulates each one with
 * the control law of tlbf_control.h evaluated at every dynamics evaluation
 * (control.rate = 0) or at a fixed rate with zero-order hold, and writes
 * OpenSim .sto files, plots (SVG + PNG) and summary.json into the output
 * folder. A run that diverges stops with TLBF_EDIVERGED and keeps what it
 * wrote. */
#ifndef TLBF_SCENARIO_H
#define TLBF_SCENARIO_H

#include "tlbf_base.h"
#include "tlbf_control.h"
#include "tlbf_simbody.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum tlbf_trajectory_type {
    TLBF_TRAJ_STEP = 0,     /* goal-position command: x_d = goal, xdot_d = xddot_d = 0 */
    TLBF_TRAJ_MIN_JERK      /* quintic from the initial value to the goal over `duration` */
} tlbf_trajectory_type;

typedef struct tlbf_scenario_task {
    char *name;
    tlbf_task_type type;
    int rows;
    char **coordinates;         /* COORDINATES: rows names */
    char *body;                 /* STATION, ORIENTATION */
    double point[3];            /* STATION: point on the body (body frame, m) */
    int goal_is_offset;         /* goal given relative to the initial value */
    double goal[TLBF_TASK_MAX_COORDS]; /* coordinates (rad / m), station position (m, ground),
                                   orientation: ground X-Y-Z body-fixed angles, or with
                                   goal_is_offset a rotation vector (rad, ground) */
    double kp[TLBF_TASK_MAX_COORDS], kv[TLBF_TASK_MAX_COORDS];
    tlbf_trajectory_type trajectory;
    double trajectory_duration;
} tlbf_scenario_task;

typedef struct tlbf_name_value {
    char *name;
    double value;
} tlbf_name_value;

typedef struct tlbf_scenario {
    char *source;               /* file it came from */
    char *name, *description;
    char *model;                /* model path, resolved against the scenario's folder */
    int n_variants;
    char **variants;            /* NULL entries: the model file's default variant */
    int n_passive;              /* passive coordinates; names locked in a variant are skipped */
    char **passive;
    int n_passive_variant;      /* per-variant overrides ("passive": {"variant": [...]}) */
    char **passive_variant_name;
    int *passive_variant_count;
    char ***passive_variant;
    int n_initial_q, n_initial_u;
    tlbf_name_value *initial_q, *initial_u;
    int n_tasks;
    tlbf_scenario_task *tasks;
    double posture_kp, posture_kv;  /* tau0 = M (-kp (q - q_initial) - kv u) (0: no posture control) */
    int n_constraint_force;     /* commanded multipliers by coupling name (MATH 4.1) */
    tlbf_name_value *constraint_force;
    double duration;
    tlbf_sb_integrator_options integrator;
    double control_rate;        /* Hz; 0 = at every dynamics evaluation */
    double output_interval;     /* s */
    int plots;
    double max_task_error;      /* divergence bounds (<= 0: automatic) */
    double max_constraint_error;
    char *figure_name, *figure_title;
    char *figure_task_label;    /* y label of the response panel ("angle (rad)") */
    int n_figure_torques;
    char **figure_torques;      /* coordinate names for the overlaid torque panel */
    int n_figure_rows;
    char **figure_rows;         /* task rows for the response panel (default: all) */
} tlbf_scenario;

/* Read a scenario; errors name the file and the element (tasks[1].kp). */
int tlbf_scenario_read(const char *path, tlbf_scenario *sc, tlbf_error *err);
/* From text; relative model paths resolve against base_dir (NULL: cwd). */
int tlbf_scenario_read_string(const char *text, const char *source_name, const char *base_dir,
                              tlbf_scenario *sc, tlbf_error *err);
void tlbf_scenario_free(tlbf_scenario *sc);
/* 1 if the JSON file looks like a scenario (an object with "tasks"). */
int tlbf_scenario_file_is_scenario(const char *path);

/* ---------------------------------------------------------------- results */

typedef struct tlbf_variant_result {
    char *variant;
    int status;                 /* 0, or the code that stopped the run */
    char message[TLBF_ERROR_MESSAGE_SIZE];
    int n, mc, k, np;
    double t_end;
    long steps, evaluations, control_evaluations;
    double wall_seconds, real_time_factor;  /* simulated seconds per wall second */
    double cpu_seconds, cpu_real_time_factor; /* the same per CPU second of this process
                                                 (differs on a loaded machine) */
    double max_closed_form_error;       /* coordinate and station rows, over all samples */
    double max_closed_form_error_orientation;
    double max_passive_torque;          /* max |S_p tau| over every control evaluation */
    double max_torque;                  /* max |tau| over every control evaluation */
    double max_constraint_error;        /* max |phi| over the samples */
    double max_lambda_mismatch;         /* |lambda of the law - lambda of forward dynamics| */
    double max_task_accel_error;        /* |J udot + Jdot u - f*| at the samples */
    double final_task_error;            /* max |e| at the end */
    /* sampled series (n_samples rows): time, task x (k), tau (n), system coordinate names */
    int n_samples;
    double *t, *x, *xd, *tau;
    char **coord_names;         /* n, borrowed from the system until free */
    char **row_names;           /* k */
} tlbf_variant_result;

typedef struct tlbf_scenario_result {
    int n_variants;
    tlbf_variant_result *v;
    /* figure torques, every variant against variant 0 at the common samples:
     * max |tau_i - tau_0| and max |tau_0| per named coordinate (NaN if absent) */
    int n_compare;
    double *max_dtau;           /* n_variants x n_compare, row-major */
    double *max_tau;            /* n_variants x n_compare */
    double *max_dx;             /* n_variants: max |x_i - x_0| over the task rows */
} tlbf_scenario_result;

typedef struct tlbf_scenario_options {
    const char *out_dir;        /* NULL: no files */
    int no_plots;
    double duration;            /* > 0 overrides the scenario's */
} tlbf_scenario_options;

int tlbf_scenario_run(const tlbf_scenario *sc, const tlbf_scenario_options *opt,
                      tlbf_scenario_result *res, tlbf_error *err);
void tlbf_scenario_result_free(tlbf_scenario_result *res);

/* Closed-form solution of e'' + kv e' + kp e = 0 with e(0) = e0, e'(0) = e0dot
 * (under-, critically and over-damped). */
double tlbf_second_order_response(double kp, double kv, double e0, double e0dot, double t);

#ifdef __cplusplus
}
#endif
#endif
