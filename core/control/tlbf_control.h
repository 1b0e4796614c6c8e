/* tlbf_control.h - task-level (operational-space) control of constrained
 * systems: the algebra, tasks on a compiled system, and closed-loop scenarios
 * with their simulation driver. */
#ifndef TLBF_CONTROL_H
#define TLBF_CONTROL_H

#include "tlbf_analysis.h"
#include "tlbf_base.h"
#include "tlbf_dynamics.h"
#include "tlbf_qp.h"
#include "tlbf_simbody.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ================================================================== */
/* the control algebra and tasks */
/* ================================================================== */

/* task-level (operational-space) control of constrained
 * systems with passive joints (docs/math.md sections 2-5; docs/control.md).
 *
 * Equations of motion (docs/math.md sec. 2):  M qdd + b + g - Phi^T lambda = tau,
 * phi(q) = 0, so Phi qdd = -Phidot u. Tasks x(q) with Jacobian J (k x n) and
 * bias Jdot u.
 *
 * Two layers:
 *  - the algebra (control.c): on dense column-major arrays M, b, g, Phi,
 *    Phidot u, J, Jdot u it computes every quantity of docs/math.md sec. 2-4 and the
 *    control law (39)-(41) with the passive-joint condition S_p tau = 0 of
 *    sec. 5.3. A workspace is sized once (tlbf_control_alloc, GSL style); the
 *    per-step calls allocate nothing. Factorizations are LAPACK Cholesky /
 *    LU / SVD; inverses are formed only for the quantities that are
 *    themselves outputs (Lambda_Phi, Lambda_c, Lambda).
 *  - tasks on a compiled system (control_task.c): coordinate, station and
 *    frame-orientation tasks and stacks of them, evaluated from a tlbf_state,
 *    and tlbf_control_eval, which queries the state and runs the algebra.
 *
 * Rank: Phi M^-1 Phi^T, J Theta M^-1 Theta^T J^T and J M^-1 J^T are
 * factorized by Cholesky with a reciprocal condition estimate (the pivot
 * ratio min L_ii^2 / max A_ii, refined by LAPACK's dpocon when it is below
 * 1e-6); a failed factorization or rcond below `rank_tol` is TLBF_ERANK with
 * a message saying which matrix. */

/* ------------------------------------------------------------ the algebra */

typedef struct tlbf_control {
    int n;           /* generalized coordinates */
    int mc;          /* constraint rows (0 allowed) */
    int k;           /* task rows (>= 1) */
    int np;          /* passive coordinates (tlbf_control_set_passive) */
    double rank_tol; /* rcond threshold for TLBF_ERANK (default 1e-11) */

    /* Outputs of tlbf_control_compute (read only; column-major). */
    double *Lambda_Phi; /* mc x mc   (Phi M^-1 Phi^T)^-1 */
    double *Phibar;     /* n x mc    M^-1 Phi^T Lambda_Phi */
    double *Theta;      /* n x n     I - Phibar Phi */
    double *alpha;      /* mc        Phibar^T b - Lambda_Phi Phidot u */
    double *rho;        /* mc        Phibar^T g */
    double *Jc;         /* k x n     J Theta */
    double *Lambda_c;   /* k x k     (J M^-1 Theta^T J^T)^-1 */
    double *Jbar_c;     /* n x k     M^-1 Theta^T J^T Lambda_c */
    double *mu_c;       /* k         Jbar_c^T b - Lambda_c (Jdot u - J Phibar Phidot u) */
    double *p_c;        /* k         Jbar_c^T g */
    double *NcT;        /* n x n     N_c^T = Theta^T - Theta^T J^T Jbar_c^T */
    double *Lambda;     /* k x k     (J M^-1 J^T)^-1            (unconstrained, sec. 3) */
    double *Jbar;       /* n x k     M^-1 J^T Lambda */
    double *mu;         /* k         Jbar^T b - Lambda Jdot u */
    double *p;          /* k         Jbar^T g */
    double *NT;         /* n x n     N^T = I - J^T Jbar^T */
    double rcond_Phi;   /* rcond estimate of Phi M^-1 Phi^T (1 when mc == 0) */
    double rcond_c;     /* rcond of J M^-1 Theta^T J^T */
    double rcond_u;     /* rcond of J M^-1 J^T */

    /* Outputs of tlbf_control_law. */
    double *Fc;        /* k   Lambda_c f* + mu_c + p_c */
    double *Gamma_par; /* n   Theta^T J^T Fc + N_c^T tau0 (the motion-producing part) */
    double *nu;        /* mc  tau = Gamma_par + Phi^T nu */
    double *tau;       /* n   the control torque */
    double *lambda;    /* mc  the constraint multipliers it produces: alpha + rho - nu */
    double *
        tau0_used; /* n   the null-space torque actually applied (tau0 + correction when np > mc) */
    double passive_residual; /* ||S_p tau||_2 after the solve (0 to rounding unless np > mc
                                and the passive condition is inconsistent) */

    void *priv; /* workspace (private) */
} tlbf_control;

/* Allocate a workspace for n coordinates, mc constraint rows and k task rows. */
int tlbf_control_alloc(int n, int mc, int k, tlbf_control **ctl, tlbf_error *err);
void tlbf_control_free(tlbf_control *ctl);

/* Passive (unactuated) coordinates: S_p has rows e_idx[i]^T. Sizes the
 * passive solve once; may be called again to change the set. np = 0 clears.
 * With np == mc, S_p Phi^T must be invertible (checked at every law call,
 * since Phi may depend on q). */
int tlbf_control_set_passive(tlbf_control *ctl, int np, const int *idx, tlbf_error *err);

/* All quantities of docs/math.md sec. 2-4 from
 *   M (n x n, SPD), b, g (n), Phi (mc x n), Phidot_u (mc), J (k x n), Jdot_u (k).
 * Phi/Phidot_u may be NULL when mc == 0. Allocation-free.
 * TLBF_ENUMERIC: M not SPD or non-finite input; TLBF_ERANK: Phi or J Theta
 * (or J) rank-deficient. */
int tlbf_control_compute(tlbf_control *ctl, const double *M, const double *b, const double *g,
                         const double *Phi, const double *Phidot_u, const double *J,
                         const double *Jdot_u, tlbf_error *err);

/* The control law (39)-(41) after tlbf_control_compute (which keeps copies
 * of Phi and J):
 *   tau + Phi^T lambda = Theta^T J^T (Lambda_c f* + mu_c + p_c) + Phi^T (alpha + rho) + N_c^T tau0,
 *   S_p tau = 0,
 * solved as docs/math.md 5.3: tau = Gamma_par + Phi^T nu with (S_p Phi^T) nu = -S_p Gamma_par
 *   np == mc: unique nu (LU; TLBF_ERANK if S_p Phi^T is singular),
 *   np <  mc: the nu closest to nu_d (minimum norm when no constraint force is commanded),
 *   np >  mc: (delta tau0, nu) of minimum norm solving S_p (Gamma_par(tau0 + delta) + Phi^T nu) = 0
 *             in least squares (SVD); passive_residual says whether it was consistent.
 * fstar (k) is the commanded task acceleration; tau0 (n) the null-space torque
 * (NULL = 0); lambda_d (mc) a commanded constraint force (NULL = none; MATH 4.1:
 * nu_d = alpha + rho - lambda_d, met exactly when np == 0, as closely as the
 * passive condition allows otherwise). Results in ctl->tau, ctl->lambda, ... and,
 * if not NULL, copied to tau (n) and lambda (mc). Allocation-free. */
int tlbf_control_law(tlbf_control *ctl, const double *fstar, const double *tau0,
                     const double *lambda_d, double *tau, double *lambda, tlbf_error *err);

/* f* = Kp (x_d - x) + Kv (xdot_d - xdot) + xddot_d with diagonal gains given
 * the position error e = x_d - x (orientation tasks use a rotation error) and
 * the velocity error edot = xdot_d - xdot; xddot_d may be NULL. */
void tlbf_control_fstar(int k, const double *kp, const double *kv, const double *e,
                        const double *edot, const double *xddot_d, double *fstar);

/* ------------------------------------------------------------------ tasks */

typedef enum tlbf_task_type {
    TLBF_TASK_COORDINATES = 0, /* x = selected generalized coordinates */
    TLBF_TASK_STATION,         /* x = ground position of a point fixed on a body (3) */
    TLBF_TASK_ORIENTATION      /* a body frame's orientation (3 rows: angular velocity) */
} tlbf_task_type;

#define TLBF_TASK_MAX_COORDS 16

typedef struct tlbf_task {
    tlbf_task_type type;
    char name[64];
    int rows;                         /* 1..16 (coordinates) or 3 */
    int coords[TLBF_TASK_MAX_COORDS]; /* COORDINATES: system coordinate indices */
    int body;                         /* STATION, ORIENTATION: description body index */
    double station[3];                /* STATION: point in body coordinates */
} tlbf_task;

/* A stack of tasks: rows stacked in order; k = sum of rows. */
typedef struct tlbf_task_stack {
    int n_tasks;
    tlbf_task *tasks;
    int k;
} tlbf_task_stack;

/* Evaluate the stack on a state (realized by the caller or by the queries):
 *   x (k): coordinates, station positions, or for orientation tasks the body's
 *          ground-frame rotation as OpenSim body-fixed X-Y-Z angles (for output);
 *   xdot (k) = J u (angular velocity for orientation tasks);
 *   J (k x n) and Jdot_u (k); R (9 per orientation task, in task order, may be
 *   NULL when the stack has none): the body's rotation matrix.
 * work: at least TLBF_TASK_WORK_PER_COORD * n doubles. */
#define TLBF_TASK_WORK_PER_COORD 8 /* q (n), u (n) and a 6 x n frame Jacobian */
int tlbf_task_stack_eval(const tlbf_system *sys, tlbf_state *st, const tlbf_task_stack *stack,
                         double *x, double *xdot, double *J, double *Jdot_u, double *R,
                         double *work, tlbf_error *err);

/* Orientation error e (3, ground frame) with R_d = R_err R: the rotation
 * vector (axis * angle, angle in [0, pi]) of R_d R^T. */
void tlbf_rotation_error(const double R_d[9], const double R[9], double e[3]);

/* Inverse of tlbf_rotation_from_xyz: body-fixed X-Y-Z angles of R. */
void tlbf_rotation_to_xyz(const double R[9], double angles[3]);

/* --------------------------------------------------- evaluation on a state */

/* Buffers for tlbf_control_eval, sized once for a system and a stack. */
typedef struct tlbf_control_buffers {
    int n, mc, k;
    double *M, *b, *g, *Phi, *Phidot_u, *J, *Jdot_u, *x, *xdot, *R, *work;
    /* 1 when every coupling is linear and every joint has u = qdot: then Phi
     * is constant and Phidot u = 0 (MATH 2, eq. (37)), so tlbf_control_eval
     * queries Phi once and reuses it (phi_ready). Set phi_constant = 0 to
     * query at every call. */
    int phi_constant, phi_ready;
} tlbf_control_buffers;

int tlbf_control_buffers_alloc(const tlbf_system *sys, const tlbf_task_stack *stack,
                               tlbf_control_buffers *buf, tlbf_error *err);
void tlbf_control_buffers_free(tlbf_control_buffers *buf);

/* Query M, b, g, Phi, Phidot u and the stack's J, Jdot u, x, xdot on st into
 * buf, then tlbf_control_compute. */
int tlbf_control_eval(const tlbf_system *sys, tlbf_state *st, const tlbf_task_stack *stack,
                      tlbf_control_buffers *buf, tlbf_control *ctl, tlbf_error *err);

/* ================================================================== */
/* scenarios and the simulation driver */
/* ================================================================== */

/* Closed-loop task-control scenarios (docs/control.md):
 * a JSON file names a model and its variants, the passive coordinates, the
 * initial state, a stack of tasks with goals (or minimum-jerk trajectories)
 * and gains, the duration, the integrator accuracy, the control rate and the
 * outputs. tlbf_scenario_run validates every variant first (names, ranges,
 * gains, rank of J Theta at the initial state), then simulates each one with
 * the control law of tlbf_control.h evaluated at every dynamics evaluation
 * (control.rate = 0) or at a fixed rate with zero-order hold, and writes
 * OpenSim .sto files, plots (SVG + PNG) and summary.json into the output
 * folder. A run that diverges stops with TLBF_EDIVERGED and keeps what it
 * wrote; one that meets a bound of tlbf_run_limits (steps, rows, wall time)
 * stops with TLBF_EMAXITER and keeps what it wrote. Messages name the
 * scenario file and the variant. */

/* Accepted ranges of scenario values (docs/limits.md). Outside them a run is
 * not a physical motion, or could not finish: the reader rejects the value
 * with the file, line, key and range. */
#define TLBF_SCENARIO_MAX_KP 1e8         /* 1/s^2: closed-loop frequency 1e4 rad/s */
#define TLBF_SCENARIO_MAX_KV 1e5         /* 1/s: critical damping of kp = 2.5e9 */
#define TLBF_SCENARIO_MIN_INTERVAL 1e-6  /* s: output interval (1 MHz sampling) */
#define TLBF_SCENARIO_MAX_RATE 1e6       /* Hz: control rate */
#define TLBF_SCENARIO_MIN_MAX_STEP 1e-7  /* s: integrator maximum step (when set) */
#define TLBF_SCENARIO_MIN_ACCURACY 1e-14 /* relative accuracy: a few ulp above rounding */
#define TLBF_SCENARIO_MAX_SPEED 1e3      /* rad/s or m/s: initial speeds (10^4 rpm) */
#define TLBF_SCENARIO_MAX_LENGTH 1e3     /* m: station points and station goals */
#define TLBF_SCENARIO_MAX_FORCE 1e6      /* N or N m: commanded constraint forces */
/* Tasks of one kind a scenario may stack: each orientation task keeps a 3x3
 * desired rotation per control evaluation on the stack; 8 is the three body
 * segments of an arm with room to spare. */
#define TLBF_SCENARIO_MAX_ORIENTATION_TASKS 8

/* An output file name taken from an input (a variant, a figure name) must
 * stay inside the output folder: non-empty, no '/', '\\' or "..", no control
 * characters. TLBF_EINVAL naming `what` otherwise. */
int tlbf_output_name_check(const char *name, const char *what, tlbf_error *err);

typedef enum tlbf_trajectory_type {
    TLBF_TRAJ_STEP = 0, /* goal-position command: x_d = goal, xdot_d = xddot_d = 0 */
    TLBF_TRAJ_MIN_JERK  /* quintic from the initial value to the goal over `duration` */
} tlbf_trajectory_type;

typedef struct tlbf_scenario_task {
    char *name;
    tlbf_task_type type;
    int rows;
    char **coordinates;                /* COORDINATES: rows names */
    char *body;                        /* STATION, ORIENTATION */
    double point[3];                   /* STATION: point on the body (body frame, m) */
    int goal_is_offset;                /* goal given relative to the initial value */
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
    char *source; /* file it came from */
    char *name, *description;
    char *model; /* model path, resolved against the scenario's folder */
    int n_variants;
    char **variants; /* NULL entries: the model file's default variant */
    int n_passive;   /* passive coordinates; names locked in a variant are skipped */
    char **passive;
    int n_passive_variant; /* per-variant overrides ("passive": {"variant": [...]}) */
    char **passive_variant_name;
    int *passive_variant_count;
    char ***passive_variant;
    int n_initial_q, n_initial_u;
    tlbf_name_value *initial_q, *initial_u;
    int n_tasks;
    tlbf_scenario_task *tasks;
    double posture_kp,
        posture_kv;         /* tau0 = M (-kp (q - q_initial) - kv u) (0: no posture control) */
    int n_constraint_force; /* commanded multipliers by coupling name (MATH 4.1) */
    tlbf_name_value *constraint_force;
    double duration;
    tlbf_sb_integrator_options integrator;
    double control_rate;    /* Hz; 0 = at every dynamics evaluation */
    double output_interval; /* s */
    int plots;
    double max_task_error; /* divergence bounds (<= 0: automatic) */
    double max_constraint_error;
    char *figure_name, *figure_title;
    char *figure_task_label; /* y label of the response panel ("angle (rad)") */
    int n_figure_torques;
    char **figure_torques; /* coordinate names for the overlaid torque panel */
    int n_figure_rows;
    char **figure_rows;     /* task rows for the response panel (default: all) */
    tlbf_run_limits limits; /* "limits": max_steps, max_rows, max_wall_seconds (0: defaults) */
    /* "actuation" (docs/control.md, "Muscle actuation"): ideal joint torques
     * by the law (39) (the default), or the model's muscles with activations
     * from the QP min ||a||^2 s.t. (45), 0 <= a <= 1, at every control
     * evaluation. */
    int muscles;                     /* 1: "actuation": "muscles" */
    tlbf_qp_solver muscle_solver;    /* "solver" (sphere) */
    int muscle_physiology;           /* "physiology" (1): force-length-velocity gains */
    double activation_time_constant; /* s; 0: none (activations = the QP's command) */
    int n_torque_actuators;          /* "torques": coordinates that keep ideal torque */
    char **torque_actuators;         /*   actuators, always in the QP (cost (tau/F)^2) */
    double torque_optimal_force;     /*   F (N m or N; 100) */
    int n_reserves;                  /* "reserves": the declared fallback, used only */
    char **reserves;                 /*   when the muscles (and torques) cannot meet (45) */
    double reserve_optimal_force;    /*   F (N m or N; 10) */
} tlbf_scenario;

/* Read a scenario. Errors name the file, the line and the element
 * (tasks[1].kp); unknown keys are errors at every level (with a suggestion
 * when one is close), and so are values outside the TLBF_SCENARIO_* ranges
 * and output names that would leave the output folder. */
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
    int status; /* 0, or the code that stopped the run */
    char message[TLBF_ERROR_MESSAGE_SIZE];
    int n, mc, k, np;
    double t_end;
    long steps, evaluations, control_evaluations;
    double wall_seconds, real_time_factor;    /* simulated seconds per wall second */
    double cpu_seconds, cpu_real_time_factor; /* the same per CPU second of this process
                                                 (differs on a loaded machine) */
    double max_closed_form_error;             /* coordinate and station rows, over all samples */
    double max_closed_form_error_orientation;
    double max_passive_torque;   /* max |S_p tau| over every control evaluation */
    double max_torque;           /* max |tau| over every control evaluation */
    double max_constraint_error; /* max |phi| over the samples */
    double max_lambda_mismatch;  /* |lambda of the law - lambda of forward dynamics| */
    double max_task_accel_error; /* |J udot + Jdot u - f*| at the samples */
    double final_task_error;     /* max |e| at the end */
    /* sampled series (n_samples rows): time, task x (k), tau (n), system coordinate names */
    int n_samples;
    double *t, *x, *xd, *tau;
    char **coord_names; /* n, borrowed from the system until free */
    char **row_names;   /* k */
    /* muscle actuation (zero with torques): over every control evaluation */
    int n_muscles;
    long qp_solves, qp_infeasible;  /* evaluations; of which the muscles (and torques)
                                      could not meet (45) */
    long qp_reserve_used, qp_unmet; /* of those: met with the reserves; met by nothing (the
                                       best activations applied) */
    double first_infeasible_t, last_infeasible_t; /* of the muscles' shortfall; NaN: never */
    double max_infeasible_residual;               /* max |G tau - rhs| the muscles left (N m, N) */
    double max_infeasible_residual_t;
    double max_reserve_force;              /* max |F x| of a reserve */
    double min_activation, max_activation; /* over the samples */
    /* at the samples where the QP was feasible: |J udot + Jdot u - f*| (forward
     * dynamics with the muscle forces) and |phi| */
    double max_task_accel_error_feasible, max_constraint_error_feasible;
    long feasible_samples, infeasible_samples;
    /* evaluations at which a muscle's path could not be solved (that muscle
     * left out there), the first time and muscle */
    long path_unsolved;
    double path_unsolved_first_t;
    char path_unsolved_muscle[64];
} tlbf_variant_result;

typedef struct tlbf_scenario_result {
    int n_variants;
    tlbf_variant_result *v;
    /* figure torques, every variant against variant 0 at the common samples:
     * max |tau_i - tau_0| and max |tau_0| per named coordinate (NaN if absent) */
    int n_compare;
    double *max_dtau; /* n_variants x n_compare, row-major */
    double *max_tau;  /* n_variants x n_compare */
    double *max_dx;   /* n_variants: max |x_i - x_0| over the task rows */
} tlbf_scenario_result;

typedef struct tlbf_scenario_options {
    const char *out_dir; /* NULL: no files */
    int no_plots;
    double duration; /* > 0 overrides the scenario's */
} tlbf_scenario_options;

int tlbf_scenario_run(const tlbf_scenario *sc, const tlbf_scenario_options *opt,
                      tlbf_scenario_result *res, tlbf_error *err);
/* The same with run limits and progress reports: the positive fields of
 * `limits` override the scenario's own ("limits" key), which override the
 * defaults; limits->progress (if set) is called about every
 * progress_interval wall seconds of each variant. limits may be NULL. */
int tlbf_scenario_run_limited(const tlbf_scenario *sc, const tlbf_scenario_options *opt,
                              const tlbf_run_limits *limits, tlbf_scenario_result *res,
                              tlbf_error *err);
void tlbf_scenario_result_free(tlbf_scenario_result *res);

/* Closed-form solution of e'' + kv e' + kp e = 0 with e(0) = e0, e'(0) = e0dot
 * (under-, critically and over-damped). */
double tlbf_second_order_response(double kp, double kv, double e0, double e0dot, double t);

/* ================================================================== */
/* reach R1: task-level control with null-space effort descent        */
/* ================================================================== */

/* Reconstruction R1 of the trajectory model (tlbf_analysis.h has the law
 * and tlbf_reach_r1_options; docs/prediction.md, "R1"), on a posture
 * workspace (its system, muscles and effort QP), the hand point given by
 * description body and station. core/control/reach_r1.c. */
typedef struct tlbf_reach_r1 tlbf_reach_r1;

/* TLBF_EINVAL for gains that are not positive (kp, kv) or negative (k_U,
 * kv_posture), and for a task with as many rows as coordinates. */
int tlbf_reach_r1_create(tlbf_posture *ws, int hand_body, const double hand_station[3],
                         const tlbf_reach_r1_options *opt, const double x_f[3], tlbf_reach_r1 **r1,
                         tlbf_error *err);
void tlbf_reach_r1_free(tlbf_reach_r1 *r1);

/* The law at st (q and u set): tau (n), and when not NULL f* (task rows)
 * and the null-space part N_c^T tau0 (n). Allocation-free. */
int tlbf_reach_r1_law(tlbf_reach_r1 *r1, tlbf_state *st, double *tau, double *fstar,
                      double *tau_null, tlbf_error *err);
/* U_s at st and (grad not NULL) grad_q U_s (n). */
int tlbf_reach_r1_static_effort(tlbf_reach_r1 *r1, tlbf_state *st, double *Us, double *grad,
                                tlbf_error *err);
/* The control workspace of the last law call (Theta, N_c^T, Lambda_c, ...). */
const tlbf_control *tlbf_reach_r1_control(const tlbf_reach_r1 *r1);

/* The closed loop from q0 (at rest) over opt's duration. The target is
 * checked first (Newton from q0 must put the hand on it). A run that stops
 * (a bound of max_steps, a path that cannot be solved, divergence) returns
 * its code with the samples so far in res. */
int tlbf_reach_r1_run(tlbf_reach_r1 *r1, const double *q0, tlbf_reach_r1_result *res,
                      tlbf_error *err);

#ifdef __cplusplus
}
#endif
#endif
