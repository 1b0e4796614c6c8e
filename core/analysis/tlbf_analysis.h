/* tlbf_analysis.h - muscle-driven analyses on a compiled system: the
 * activation QP and muscle effort at a state (docs/math.md sec. 6-7), static
 * optimization as OpenSim does it, forward simulation with muscle states,
 * posture prediction on the self-motion manifold.
 *
 * Layering: analysis uses dynamics (system, states, muscle set) and qp;
 * core/control uses analysis (the muscle-actuated law (45) calls the
 * activation QP below). Every call takes the workspace first, the mutable
 * state second, like the rest of core. One workspace per thread. */
#ifndef TLBF_ANALYSIS_H
#define TLBF_ANALYSIS_H

#include "tlbf_base.h"
#include "tlbf_dynamics.h"
#include "tlbf_qp.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ================================================================== */
/* the activation QP and muscle effort (docs/math.md sec. 6-7)          */
/* ================================================================== */

/* With r muscles and n system coordinates, at a state:
 *   B^T = -L^T F               (n x r, column-major; F = diag(F_ii))
 *   tau_passive = -L^T f_pass  (n)
 * where F_ii is the muscle's active gain at the state (rigid tendon,
 * force-length-velocity: "physiology") or its maximum isometric force
 * (no physiology), and f_pass its passive force (0 without physiology).
 *
 * The activation QP with m rows of equalities G (m x n):
 *     minimize ||a||^2  s.t.  G B^T a = rhs - G tau_passive,  0 <= a <= 1.
 * Static effort (eq. 52) is G = E^T (the constraint basis of
 * tlbf_muscle_set_constraint_basis; the identity for unconstrained models),
 * rhs = E^T tau; the law (45) is G = Jbar^T Theta^T. */

/* Whose muscle formulas a run follows. AUTO: OpenSim 2's when the model's
 * .osim document version is below 30000 (written by OpenSim 2.x or earlier)
 * and every muscle is a Thelen2003Muscle, OpenSim 4's otherwise; the run
 * adds a note saying which and why. */
typedef enum tlbf_opensim_rules {
    TLBF_OPENSIM_AUTO = 0,
    TLBF_OPENSIM_4,
    TLBF_OPENSIM_2
} tlbf_opensim_rules;

typedef struct tlbf_effort tlbf_effort;

typedef struct tlbf_effort_options {
    tlbf_qp_solver solver; /* TLBF_QP_SPHERE (default) */
    int physiology;        /* 1 (default): F_ii = active gain, passive counted;
                              0: F_ii = max isometric force, no passive */
    /* F_ii's formula with physiology: TLBF_OPENSIM_4 (the rigid-tendon
     * active gain above), TLBF_OPENSIM_2 (OpenSim 2's isokinetic force at
     * a = 1, elastic tendon, its passive force inside F_ii and f_pass 0, as
     * tlbf so with --physiology opensim2; Thelen2003Muscle only), or AUTO
     * (default: the model file decides, as for tlbf so; tlbf_effort_rules
     * says which). */
    tlbf_opensim_rules rules;
    double speed_scale;    /* 1 (default): velocities from the state's u;
                              0: isometric (speeds taken as 0) */
    tlbf_qp_options qp;    /* passed to the QP workspace (defaults) */
    int skip_unsolved;     /* 0 (default): a path the engine cannot solve is an error;
                              1: that muscle is left out at that state (its column of B^T
                              and its passive force 0, so its activation comes out 0),
                              counted in tlbf_effort_result.unsolved */
} tlbf_effort_options;

void tlbf_effort_options_default(tlbf_effort_options *o);

/* A workspace over the set's muscles (sized at create: no allocation per
 * solve). The set must outlive it; one per thread, as the set. */
int tlbf_effort_create(tlbf_muscle_set *set, const tlbf_effort_options *opt, tlbf_effort **ws,
                       tlbf_error *err);
void tlbf_effort_free(tlbf_effort *ws);
/* The formula F_ii follows (AUTO resolved): TLBF_OPENSIM_4 or TLBF_OPENSIM_2. */
tlbf_opensim_rules tlbf_effort_rules(const tlbf_effort *ws);

typedef struct tlbf_effort_result {
    tlbf_qp_status status; /* of the bounded QP */
    int feasible;          /* 0: the muscles cannot meet the demand (U = +INFINITY) */
    int bounds_active;     /* 1: the least-norm activations (47) leave [0, 1] */
    double U;              /* ||a||^2 of the bounded QP (50)/(52) */
    double U_least_norm;   /* the closed form (48) with G: rhs^T (G B^T B G^T)^-1 rhs */
    double residual;       /* max |G (B^T a + tau_passive) - rhs| at the returned a */
    double kkt;            /* tlbf_qp_kkt_max of the QP's certificate */
    int unsolved;          /* muscles left out for an unsolved path (skip_unsolved) */
    int first_unsolved;    /* the first of them (-1: none) */
} tlbf_effort_result;

/* B^T (n x r, leading dimension n) and tau_passive (n; may be NULL) at st. */
int tlbf_effort_matrices(tlbf_effort *ws, tlbf_state *st, double *BT, double *tau_passive,
                         tlbf_error *err);

/* The activation QP above at st (G: m x n, leading dimension ldg; rhs: m).
 * a (r) gets the bounded solution, a_least_norm (r, may be NULL) the
 * least-norm one (47). Returns 0 when solved; TLBF_EINFEASIBLE when the
 * muscles cannot meet the demand (res filled, a the least-squares best
 * within the bounds, the message saying by how much), other codes as
 * tlbf_qp_solve. */
int tlbf_activation_qp(tlbf_effort *ws, tlbf_state *st, int m, const double *G, int ldg,
                       const double *rhs, double *a, double *a_least_norm,
                       tlbf_effort_result *res, tlbf_error *err);

/* Static effort at st (eq. 52 with the hand load as a generalized force):
 * G = E^T, rhs = E^T (g(q) + tau_load); tau_load (n) may be NULL. */
int tlbf_effort_static(tlbf_effort *ws, tlbf_state *st, const double *tau_load, double *a,
                       tlbf_effort_result *res, tlbf_error *err);

/* The muscular capacity of eq. (49) on the constraint manifold:
 * C = E^T L^T F F^T L E (p x p, leading dimension p). */
int tlbf_effort_capacity(tlbf_effort *ws, tlbf_state *st, double *C, tlbf_error *err);

/* The activation QP with n_act further actuators (torque actuators and
 * reserves, as OpenSim's CoordinateActuator): actuator j adds the
 * generalized force optimal_force[j] x[j] at system coordinate coord[j],
 * x[j] unbounded, and x[j]^2 to the cost:
 *     minimize ||a||^2 + ||x||^2
 *     s.t.  G (B^T a + tau_passive + sum_j optimal_force[j] x[j] e_coord[j]) = rhs,
 *           0 <= a <= 1.
 * At most one actuator per coordinate (n_act <= n). Returns and fills res
 * as tlbf_activation_qp (U and U_least_norm count x too). */
int tlbf_activation_qp_actuated(tlbf_effort *ws, tlbf_state *st, int m, const double *G, int ldg,
                                const double *rhs, int n_act, const int *coord,
                                const double *optimal_force, double *a, double *x,
                                tlbf_effort_result *res, tlbf_error *err);

/* B^T (n x r) and tau_passive (n) of the workspace's last evaluation (any
 * call above), valid until the next call: what the caller needs to apply
 * the activations without evaluating the paths again. */
const double *tlbf_effort_last_BT(const tlbf_effort *ws);
const double *tlbf_effort_last_tau_passive(const tlbf_effort *ws);

/* ================================================================== */
/* static optimization (docs/static-optimization.md)                    */
/* ================================================================== */

/* OpenSim's StaticOptimization (docs/static-optimization.md) over a motion:
 * the motion is processed as tlbf_invdyn_run does it (pad, low-pass,
 * quintic splines), and at every sample of the processed grid inside the
 * motion (and inside [t_from, t_to]) the activations x of the r muscles and
 * the controls of the reserve actuators solve
 *
 *     minimize  sum_i |x_i|^P
 *     s.t.      G (B^T x_muscles + R x_reserves) = G tau_id,  bounds on x
 *
 * with tau_id = M qddot + b + g (tlbf_invdyn_run's forces), B^T = -L^T F,
 * R the reserves' unit generalized forces times their optimal force and
 * G = E^T on the constraint manifold (the identity without constraints).
 * F_ii is OpenSim's Muscle::calcInextensibleTendonActiveFiberForce(s, 1):
 * the rigid-tendon active fibre force at a = 1, force-length and
 * force-velocity at the frame's fibre length and velocity (physiology), or
 * the maximum isometric force without it. Like OpenSim, the muscles' forces
 * are overridden by x F_ii, so passive fibre forces are not counted unless
 * count_passive asks for them (then G tau_passive joins the demand side).
 * With OpenSim 2's rules (rules, below) F_ii is instead OpenSim 2's
 * computeIsokineticForceAssumingInfinitelyStiffTendon(s, 1): the isometric
 * tendon force at a = 1 (elastic tendon, passive force included) times a
 * generic force-velocity factor, what OpenSim 2.x's StaticOptimizationTarget
 * used (docs/static-optimization.md).
 * Muscle activations are bounded to [0, 1]; P = 2 is a QP for the chosen QP
 * solver, other P go to Ipopt's C interface with the exact Hessian. */

/* A CoordinateActuator of OpenSim's reserve-actuator files. */
typedef struct tlbf_so_reserve {
    char *name;           /* column name in the results */
    int coordinate;       /* system coordinate index */
    double optimal_force; /* N m or N per unit control */
    double min_control, max_control; /* may be -INFINITY / INFINITY */
} tlbf_so_reserve;

typedef struct tlbf_so_reserves {
    int count;
    tlbf_so_reserve *items;
} tlbf_so_reserves;

/* Read the CoordinateActuators of an OpenSim ForceSet file (the
 * <force_set_files> of a setup); a coordinate the system does not have, a
 * non-positive optimal force, min_control > max_control or another actuator
 * class is an error naming the file, its line and the actuator. */
int tlbf_so_reserves_read(const char *path, const tlbf_system *sys, tlbf_so_reserves *out,
                          tlbf_error *err);
void tlbf_so_reserves_free(tlbf_so_reserves *r);

typedef struct tlbf_so_options {
    double lowpass_hz;    /* coordinate filter; <= 0 or NaN: none (as tlbf_invdyn_options) */
    double exponent;      /* P (default 2); P != 2 needs TLBF_QP_IPOPT; at least 1 */
    int physiology;       /* 1 (default): force-length-velocity; 0: F_ii = F0 */
    int count_passive;    /* 0 (default, as OpenSim): passive fibre forces not counted */
    tlbf_opensim_rules rules; /* F_ii's formula with physiology (default AUTO) */
    tlbf_qp_solver solver; /* TLBF_QP_SPHERE (default), TLBF_QP_ACTIVE_SET, TLBF_QP_IPOPT */
    tlbf_qp_options qp;   /* passed to the QP workspace */
    double t_from, t_to;  /* frames with t_from <= t <= t_to (defaults -/+INFINITY) */
    /* 1: the first frame is the last sample at or before t_from, as OpenSim's
     * AnalyzeTool starts (Storage::findIndex); 0 (default): t >= t_from */
    int from_sample_at_or_before;
    const tlbf_so_reserves *reserves; /* NULL: none */
    tlbf_path_engine engine;          /* TLBF_PATHS_ANALYTIC (default) */
    const char *source;               /* motion name for messages (NULL: the table's) */
    /* A frame counts as met when max |G (tau_x - tau_id)| <= met_tol max(1, |G tau_id|)
     * (default 1e-6). */
    double met_tol;
} tlbf_so_options;

void tlbf_so_options_default(tlbf_so_options *o);

/* One solved frame, valid during the callback only. */
typedef struct tlbf_so_frame {
    int index;                /* 0, 1, ... over the frames solved */
    double time;
    int n_columns;            /* r muscles then the reserves */
    const double *activation; /* n_columns: activations and reserve controls */
    const double *force;      /* n_columns: x F_ii (N) and control x optimal force */
    int met;                  /* 0: the actuators cannot meet the demand */
    double residual;          /* max |G (tau_x - tau_id)|, N m or N */
    int worst_row;            /* row of G where it is largest (a coordinate without constraints) */
    double objective;         /* sum |x_i|^P */
    tlbf_qp_status status;    /* of the solve that gave x (the fallback's when not met) */
    double kkt;               /* tlbf_qp_kkt_max of its certificate (NaN for P != 2) */
    int iterations;
} tlbf_so_frame;

/* Called after every frame; a non-zero return stops the run with that code
 * (the callback fills err). */
typedef int (*tlbf_so_frame_fn)(void *user, const tlbf_so_frame *frame, tlbf_error *err);

typedef struct tlbf_so_summary {
    int n_frames;
    int n_unmet;          /* frames the actuators could not meet */
    int n_not_optimal;    /* frames whose solver status is not TLBF_QP_OPTIMAL */
    double worst_residual;
    double worst_time;    /* of the worst residual */
    int worst_coordinate; /* system coordinate of the worst residual */
    int n_muscles, n_reserves;
    tlbf_opensim_rules rules; /* the formula used: TLBF_OPENSIM_4 or TLBF_OPENSIM_2 */
} tlbf_so_summary;

/* Column labels of the results: the muscles' names then the reserves'
 * (pointers into the system's description and opt->reserves). labels must
 * hold r + reserves entries; returns that count. */
int tlbf_so_labels(const tlbf_system *sys, const tlbf_so_options *opt, const char **labels);

/* The whole analysis. A motion that lacks a coordinate is an error naming
 * it and the muscles that span it; errors at a frame (a path the engine
 * cannot solve, a fibre of no length) stop the run naming the time, after
 * the frames before it went to the callback. Unmet frames do not stop the
 * run: they are solved in the least-squares sense (tlbf_qp_reserve_problem)
 * and reported through frame->met and the summary. notes may be NULL. */
int tlbf_so_run(const tlbf_system *sys, const tlbf_table *motion, const tlbf_so_options *opt,
                tlbf_so_frame_fn on_frame, void *user, tlbf_so_summary *summary,
                tlbf_notes *notes, tlbf_error *err);

/* tlbf_so_run into two tables (initialized here, OpenSim's names "Static
 * Optimization"; the caller frees them, also on error, when they hold the
 * frames solved before it). */
int tlbf_so_run_tables(const tlbf_system *sys, const tlbf_table *motion,
                       const tlbf_so_options *opt, tlbf_table *activation, tlbf_table *force,
                       tlbf_so_summary *summary, tlbf_notes *notes, tlbf_error *err);

/* ================================================================== */
/* forward simulation with muscles (docs/forward.md)                    */
/* ================================================================== */

/* Excitations as OpenSim's ControlSet of ControlLinear curves: per control
 * the nodes (t, value), linear between them (or steps: the next node's
 * value, use_steps), and before the first / after the last node either
 * extrapolated from the two end nodes (extrapolate, OpenSim's default) or
 * held. Read from a controls .xml (<ControlLinear name="M.excitation">
 * with <x_nodes>) or a storage file (.sto/.mot: one control per column, a
 * node per row). Names lose a ".excitation" suffix. */
typedef struct tlbf_controls {
    int n;
    char **names;
    int *n_nodes;
    double **t, **value;
    int *use_steps, *extrapolate;
    char *source; /* the file as given */
} tlbf_controls;

int tlbf_controls_read(const char *path, tlbf_controls *c, tlbf_error *err);
void tlbf_controls_free(tlbf_controls *c);
/* Control i at time t (no allocation; binary search). */
double tlbf_controls_value(const tlbf_controls *c, int i, double t);
int tlbf_controls_find(const tlbf_controls *c, const char *name); /* -1 if absent */

/* Muscle dynamics of the run: the muscle model's own (muscles/:
 * tlbf_muscle_activation_rate and tlbf_muscle_eval_state, OpenSim 4's
 * Thelen2003Muscle), or OpenSim 2's Thelen2003Muscle (constant activation
 * time constants without a floor, its own passive and tendon curves, fibre
 * damping, Vmax0): what OpenSim's published arm26 forward run was computed
 * with (docs/forward.md). */
typedef enum tlbf_muscle_dynamics {
    TLBF_MUSCLE_DYNAMICS_MODEL = 0,
    TLBF_MUSCLE_DYNAMICS_OPENSIM2,
    /* the default: OpenSim 2's for the models TLBF_OPENSIM_AUTO gives
     * OpenSim 2's rules, the model's own otherwise (a note says which) */
    TLBF_MUSCLE_DYNAMICS_AUTO
} tlbf_muscle_dynamics;

typedef struct tlbf_forward_options {
    double t_start;  /* NaN: the first row of the initial states */
    double t_end;    /* NaN: the last control node */
    double accuracy; /* <= 0: 1e-5 (OpenSim's integrator_error_tolerance) */
    int equilibrate; /* 1 (default): fibre lengths in equilibrium at the start
                        (OpenSim's solve_for_equilibrium_for_auxiliary_states) */
    tlbf_muscle_dynamics dynamics;
    tlbf_run_limits limits; /* bounds and progress (zero: defaults) */
    const char *states_source; /* initial-states file name for messages */
} tlbf_forward_options;

void tlbf_forward_options_default(tlbf_forward_options *o);

typedef struct tlbf_forward_result {
    long rows;        /* written to each file */
    long steps, evaluations;
    double t_start;   /* time of the first row */
    double t_reached; /* time of the last row written */
    tlbf_muscle_dynamics dynamics; /* used: MODEL or OPENSIM2 */
    char states_path[1024], forces_path[1024], controls_path[1024];
} tlbf_forward_result;

/* Forward simulation with muscles (docs/forward.md): every muscle of the
 * system's description (none may be a PathActuator) gets two states,
 * activation and fibre length, integrated with q and u by one integrator
 * (tlbf_integrator_create_aux): da/dt from the excitation of its control
 * (0 for a muscle with none, with a note), the fibre velocity that holds
 * the elastic tendon in equilibrium (tlbf_muscle_eval_state), and the
 * generalized force -L^T f of the tendon forces. The initial state is the
 * last row of `initial` at or before t_start; its columns must all be
 * states of this model (coordinates, <coordinate>_u, MUSCLE.activation,
 * MUSCLE.fiber_length, or OpenSim 4's /jointset/.../value paths); states
 * it lacks keep the model's defaults (noted). A control naming no muscle
 * of the model is an error. Rows are written at t_start, at every control
 * node inside the run, and at t_end, to DIR/<model>_states.sto (OpenSim's
 * column names), _forces.sto (tendon forces, N) and _controls.sto, as they
 * come: a run that stops keeps what it wrote, and the error says where it
 * stopped. notes may be NULL. */
int tlbf_forward_run(const tlbf_system *sys, const tlbf_controls *controls,
                     const tlbf_table *initial, const tlbf_forward_options *opt,
                     const char *out_dir, tlbf_forward_result *res, tlbf_notes *notes,
                     tlbf_error *err);

/* ================================================================== */
/* posture prediction (docs/prediction.md)                              */
/* ================================================================== */

/* Where the hand can be put and what it costs (docs/prediction.md). The
 * self-motion manifold M(x_o) = {q | x_h(q) = x_o} is explored in the
 * independent coordinates (tlbf_muscle_set_independent; the dependents follow
 * the couplings): Newton steps q <- q - (J_h E)^+ (x_h(q) - x_o) put the hand
 * on the target, the null space of J_h E gives the directions along M, and a
 * one-parameter family (a coordinate, or the swivel angle of the elbow about
 * the shoulder-hand axis) is traced by holding the parameter as one more
 * Newton row. U(q) is the static effort of the activation QP (52) with the
 * hand load as a generalized force; coordinates carried by ideal reserves
 * drop their rows from the equilibrium. One workspace per thread. */

/* The hand load's generalized force (n): tau_load = J_h^T (m g0 e_up), with
 * g0 = |gravity| and e_up = -gravity / g0: the gradient of the potential
 * m g0 h(q) the load adds. */
int tlbf_posture_hand_load(const tlbf_system *sys, tlbf_state *st, int body,
                           const double station[3], double load_kg, double *tau_load,
                           tlbf_error *err);

typedef enum tlbf_posture_parameter_type {
    TLBF_POSTURE_PARAM_COORDINATE = 0, /* the value of one independent coordinate */
    TLBF_POSTURE_PARAM_SWIVEL          /* the elbow's angle about the shoulder-hand axis */
} tlbf_posture_parameter_type;

typedef struct tlbf_posture_parameter {
    tlbf_posture_parameter_type type;
    int coordinate; /* COORDINATE: system coordinate index (independent) */
    /* SWIVEL: shoulder and elbow points (description body, station). The
     * angle is 0 with the elbow straight "down" (along gravity projected
     * normal to the axis), positive counter-clockwise about shoulder->hand. */
    int shoulder_body, elbow_body;
    double shoulder_station[3], elbow_station[3];
} tlbf_posture_parameter;

typedef struct tlbf_posture_options {
    int hand_body;          /* description body index */
    double hand_station[3]; /* in the body frame (m) */
    tlbf_posture_parameter parameter;
    int n_reserves;      /* independent coordinates carried by ideal reserves */
    const int *reserves; /* their system indices (copied at create) */
    tlbf_path_engine engine;
    tlbf_effort_options effort; /* speed_scale is forced to 0 (statics) */
    double tol_position;        /* Newton stop |x_h - x_o|_inf (m); <= 0: 1e-12 */
    int max_newton;             /* <= 0: 60 */
    double min_step;            /* manifold search resolution (rad); <= 0: 1e-9 */
} tlbf_posture_options;

void tlbf_posture_options_default(tlbf_posture_options *o);

/* What one posture came to, one per row of effort.csv. */
typedef enum tlbf_posture_status {
    TLBF_POSTURE_OK = 0,          /* QP solved, no bound active: U = (48) */
    TLBF_POSTURE_BOUNDS_ACTIVE,   /* QP solved with an activation at 0 or 1 */
    TLBF_POSTURE_INFEASIBLE,      /* the muscles cannot hold it: U = +inf */
    TLBF_POSTURE_JOINT_LIMIT,     /* the posture is outside a coordinate's range */
    TLBF_POSTURE_OFF_MANIFOLD,    /* Newton found no posture with that parameter */
    TLBF_POSTURE_UNREACHABLE,     /* the hand cannot reach the target */
    TLBF_POSTURE_PATH_FAILED,     /* a muscle path could not be solved */
    TLBF_POSTURE_QP_FAILED        /* the QP solver failed */
} tlbf_posture_status;
#define TLBF_POSTURE_N_STATUS 8

/* "ok", "bounds_active", "infeasible", "joint_limit", "off_manifold",
 * "unreachable", "path_failed", "qp_failed". */
const char *tlbf_posture_status_name(tlbf_posture_status s);

typedef struct tlbf_posture tlbf_posture;

/* A workspace (its own muscle set, effort workspace and state) over sys,
 * which must outlive it. Errors: a hand or parameter body out of range, a
 * parameter or reserve coordinate that is not independent. */
int tlbf_posture_create(const tlbf_system *sys, const tlbf_posture_options *opt,
                        tlbf_posture **ws, tlbf_error *err);
void tlbf_posture_free(tlbf_posture *ws);

int tlbf_posture_n(const tlbf_posture *ws);        /* system coordinates n */
int tlbf_posture_p(const tlbf_posture *ws);        /* independent coordinates p */
int tlbf_posture_muscles(const tlbf_posture *ws);  /* r */
tlbf_state *tlbf_posture_state(tlbf_posture *ws);  /* at the last posture */
tlbf_muscle_set *tlbf_posture_muscle_set(tlbf_posture *ws);

/* Hand position (ground) and the family parameter at q (n; dependents are
 * assembled from the independent entries). */
int tlbf_posture_hand(tlbf_posture *ws, const double *q, double x[3], tlbf_error *err);
int tlbf_posture_parameter_value(tlbf_posture *ws, const double *q, double *value,
                                 tlbf_error *err);

/* J_h E (3 x p, column-major): the hand's Jacobian in the independent
 * coordinates, along the constraint manifold, at q. */
int tlbf_posture_hand_jacobian(tlbf_posture *ws, const double *q, double *JE, tlbf_error *err);

/* Newton re-projection of q (n, in/out) onto x_h(q) = target, also holding
 * the parameter at *parameter when it is not NULL. Returns 0 with the hand
 * within tol_position; TLBF_EDIVERGED when Newton stalls (the message gives
 * the closest distance reached), TLBF_ERANK when the parameter does not move
 * along the manifold there. */
int tlbf_posture_project(tlbf_posture *ws, const double target[3], const double *parameter,
                         double *q, tlbf_error *err);

/* The one-parameter family at the K values (lo (K-1-k) + hi k) / (K - 1), by
 * continuation from q_start (on the manifold): upwards, then downwards from
 * the sample nearest q_start's parameter, each sample re-projected from its
 * neighbour. Q (K x n, sample k at Q + k n) gets each posture found;
 * status[k] is TLBF_POSTURE_OK when found within the limits, else
 * TLBF_POSTURE_OFF_MANIFOLD (no posture with that value: Q row NaN) or
 * TLBF_POSTURE_JOINT_LIMIT. */
int tlbf_posture_trace(tlbf_posture *ws, const double target[3], double lo, double hi, int K,
                       const double *q_start, double *Q, tlbf_posture_status *status,
                       tlbf_error *err);

/* 1 when every system coordinate of q is inside its range (to 1e-12);
 * otherwise 0 and *which gets the first offending coordinate. */
int tlbf_posture_within_limits(const tlbf_posture *ws, const double *q, int *which);

/* Static effort at q with a hand load: U = ||a||^2 of the activation QP
 * (52) with G = E^T (less the reserve rows), rhs = G (g + tau_load). a (r)
 * may be NULL. Fills *status; returns 0 also when the QP is infeasible
 * (U = +inf), a negative code (with the message) for path or QP failures. */
int tlbf_posture_effort(tlbf_posture *ws, const double *q, double load_kg, double *a,
                        tlbf_effort_result *res, tlbf_posture_status *status,
                        tlbf_error *err);

/* The posture minimizing U over the whole manifold from q (n, in/out; on
 * the manifold already): a compass search over the null space of J_h E
 * (every trial re-projected and held within the limits), halving its step
 * from step0 down to min_step, then Newton steps on the central-difference
 * gradient and Hessian of U in the tangent coordinates, kept when U falls.
 * *U gets the minimum, *evaluations the QPs spent. */
int tlbf_posture_minimize(tlbf_posture *ws, const double target[3], double load_kg,
                          double step0, double *q, double *U, int *evaluations,
                          tlbf_error *err);

/* ------------------------------------------------ the trajectory model */

/* Reconstruction R3 of the chapter's trajectory model (docs/prediction.md,
 * "The trajectory model": the chapter's eqs. (72)-(89) are missing, so this
 * is a reconstruction, not the chapter's method): minimize the discretized
 * action I = h sum_k U_k of the criterion (91) over the knots q_1..q_N of a
 * movement from q_0 with the hand at x_f at the end (core/analysis/
 * posture_reach.c has the formula and the readings of l_o and v_o). */
typedef struct tlbf_reach_options {
    int knots;       /* N >= 1 (default 10) */
    double duration; /* t_f - t_o, s (default 1) */
    int n_speed_terms; /* coordinates with the q-dot^2 term of (91) */
    const int *speed_coords;     /* their system indices (independent) */
    const double *speed_weights; /* and weights (1 in (91)) */
    int max_iterations;          /* BFGS iterations per round (default 400) */
} tlbf_reach_options;

void tlbf_reach_options_default(tlbf_reach_options *o);

typedef struct tlbf_reach_result {
    int knots, n;
    double *q;  /* (knots + 1) x n postures, knot k at q + k n */
    double *U;  /* knots: U_k of interval k */
    double action;
    double target_error; /* |x_h(q_N) - x_f|_inf, m */
    int iterations, rounds; /* BFGS iterations, augmented-Lagrangian rounds */
} tlbf_reach_result;

/* From q0 (n, on the constraints) to x_f with ws's hand point and muscles:
 * the knots minimizing I, the last on the target to ws's Newton tolerance. */
int tlbf_reach_solve(tlbf_posture *ws, const tlbf_reach_options *opt, const double *q0,
                     const double x_f[3], tlbf_reach_result *res, tlbf_error *err);
void tlbf_reach_result_free(tlbf_reach_result *res);

/* I (into *action), the U_k (knots; may be NULL) and the gradient of I (knots x p; may be
 * NULL) for the independent coordinates z (knots x p, knots 1..N) from q0. */
int tlbf_reach_action(tlbf_posture *ws, const tlbf_reach_options *opt, const double *q0,
                      const double *z, double *action, double *U, double *grad,
                      tlbf_error *err);

/* Reconstruction R1 (docs/prediction.md, "R1"): task-level control of the
 * hand to x_f by the operational-space law (40), f* = kp (x_f - x) - kv xdot,
 * with the posture descending a static effort U_s in the task's null space:
 *   tau + Phi^T lambda = Theta^T J^T (Lambda_c f* + mu_c + p_c) + Phi^T (alpha + rho)
 *                        + N_c^T tau0,
 *   tau0 = b + g - k_U grad_q U_s(q) - kv_posture M qdot
 * (the unconstrained form J^T (Lambda f* + mu + p) + N^T tau0 when there are
 * no constraints; the dependent coordinates are held passive, S_p tau = 0).
 * The bias and gravity in tau0 and the damping are what make the posture
 * settle where U_s is least on the self-motion manifold; docs/prediction.md
 * says why. The closed loop is integrated by the bridge (core/control's
 * tlbf_reach_r1_run: the algebra lives there). These are its options and
 * results, which the scenario reader and the writer below share. */
typedef enum tlbf_reach_method {
    TLBF_REACH_METHOD_R3 = 0, /* "R3" (the default): direct minimization of the action */
    TLBF_REACH_METHOD_R1,     /* "R1": the closed loop above */
    TLBF_REACH_METHOD_BOTH    /* "both": R1, then R3, compared on R3's knots */
} tlbf_reach_method;

typedef enum tlbf_reach_effort {
    TLBF_REACH_EFFORT_LENGTHS = 0, /* U_s = sum ((l_i - l_oi) / l_oi)^2, the first sum of (91) */
    TLBF_REACH_EFFORT_ACTIVATION   /* U_s = U(q) of eq. (52), ||a_o||^2 of the activation QP */
} tlbf_reach_effort;

typedef struct tlbf_reach_r1_options {
    double kp, kv;          /* hand task gains, 1/s^2 and 1/s (default 100, 20: Fig. 7's) */
    double k_U;             /* null-space gain on -grad_q U_s, N m per unit U_s per rad (1) */
    double kv_posture;      /* null-space damping, 1/s (default 20) */
    double duration;        /* s (default 2) */
    double output_interval; /* s between samples (default 0.01) */
    int knots;              /* also sample at k duration / knots (R3's knots; 0: none) */
    tlbf_reach_effort effort;
    double load_kg;  /* the activation effort's hand load (0) */
    int axes;        /* bit mask of the hand's ground axes the task holds (7: x, y, z) */
    double accuracy; /* integrator relative accuracy (default 1e-9) */
    long max_steps;  /* integrator steps; <= 0: TLBF_DEFAULT_MAX_STEPS */
    double fd_step;  /* central-difference step of the activation effort's gradient (1e-6) */
    int n_speed_terms; /* criterion (91)'s q-dot^2 terms, for U(t) (as tlbf_reach_options) */
    const int *speed_coords;
    const double *speed_weights;
} tlbf_reach_r1_options;

void tlbf_reach_r1_options_default(tlbf_reach_r1_options *o);

typedef struct tlbf_reach_r1_result {
    int samples, n, capacity;
    double *t;    /* samples */
    double *q;    /* samples x n, sample s at q + s n */
    double *u;    /* samples x n */
    double *hand; /* samples x 3, ground (m) */
    double *U;    /* criterion (91) at the sample, ldot = L u */
    double *Us;   /* the static effort U_s */
    double action;        /* integral of U dt over the samples (trapezoid) */
    double target_error;  /* |x_h - x_f|_inf at the last sample (m) */
    double final_speed;   /* |u|_inf at the last sample */
    double null_gradient; /* |Z^T grad U_s| at the last sample, Z an orthonormal basis of
                             the self-motion manifold's tangent (null space of J_h E) */
    long steps, evaluations;
    double cpu_seconds;
    /* R1 does not hold the coordinates' ranges: the first sample outside one
     * (-1: none) and the coordinate (system index) */
    int first_out_of_range, out_of_range_coordinate;
} tlbf_reach_r1_result;

void tlbf_reach_r1_result_free(tlbf_reach_r1_result *res);

/* R3's discretized action (tlbf_reach_action, opt's knots and duration) of
 * R1's movement sampled at R3's knot times (r1 must hold samples at k
 * duration / knots over the same duration), its last knot re-projected onto
 * x_f by Newton (*moved: the largest change of a coordinate, rad; may be NULL), so that R1
 * and R3 are compared on the same problem. TLBF_EINVAL when r1 lacks a knot
 * time or its duration is not opt's. */
int tlbf_reach_r1_action_on_knots(tlbf_posture *ws, const tlbf_reach_options *opt,
                                  const tlbf_reach_r1_result *r1, const double x_f[3],
                                  double *action, double *moved, tlbf_error *err);

/* ------------------------------------------------------------ sweeps */

/* A sweep is n independent work units (docs/scaling.md). Units run on
 * threads (one worker, with its own muscle set and states, per thread) and,
 * when tlbf is built with MPI and launched by mpirun, over the ranks too
 * (every thread of every rank draws its next unit from one counter on
 * rank 0, handing in the unit it finished with the request). Every finished unit is appended to a journal at once, so an
 * interrupted sweep resumes from it; results are kept in unit order, so what
 * is written from them does not depend on threads, ranks or resumption. */

typedef struct tlbf_sweep_unit {
    int code;      /* 0, or the unit's failure (TLBF_E*): the sweep goes on */
    char *message; /* the failure's message (malloc'd), NULL when code is 0 */
    int n;         /* values */
    double *values; /* malloc'd; what the unit computed */
} tlbf_sweep_unit;

typedef struct tlbf_sweep_ops {
    void *user;
    /* One worker per thread, created before the threads start. */
    int (*worker_create)(void *user, void **worker, tlbf_error *err);
    void (*worker_free)(void *user, void *worker);
    /* Compute unit `unit` into out->n, out->values (malloc'd by run). A
     * negative return with err filled records the unit as failed. */
    int (*run)(void *user, void *worker, long unit, tlbf_sweep_unit *out, tlbf_error *err);
} tlbf_sweep_ops;

typedef struct tlbf_sweep_progress {
    long done, total;    /* units finished (resumed ones included) and all */
    long resumed;        /* read back from the journal */
    double wall_seconds; /* since the sweep started */
    double rate;         /* units per wall second, this run's units only */
    double seconds_left; /* INFINITY until a unit finished */
} tlbf_sweep_progress;
typedef void (*tlbf_sweep_progress_fn)(void *user, const tlbf_sweep_progress *p);

/* "12/40 units (30%), 3.1 units/s, about 9 s left" */
void tlbf_sweep_progress_format(const tlbf_sweep_progress *p, char *buf, size_t size);

typedef struct tlbf_sweep_options {
    int threads;           /* per process; <= 0: every core of the machine */
    const char *journal;   /* file of finished units, for resuming; NULL: none */
    const char *signature; /* what the units compute (one line, no tabs): a journal written
                              for another signature is refused */
    int use_mpi;           /* 1: use the MPI ranks when launched by mpirun */
    tlbf_sweep_progress_fn progress; /* called on the root, serialized; NULL: none */
    void *progress_user;
    double progress_interval; /* wall seconds between reports; <= 0: 1 s */
} tlbf_sweep_options;

typedef struct tlbf_sweep_result {
    long n_units;
    tlbf_sweep_unit *units; /* n_units in unit order, on the root only */
    long resumed, computed, failed;
    int rank, ranks, threads;
    int is_root; /* 1 on rank 0 (always without MPI): the process that writes */
    double wall_seconds;
} tlbf_sweep_result;

/* 1 when this tlbf was built with MPI; 1 when this process was launched by
 * mpirun (Open MPI's or a PMI environment). */
int tlbf_sweep_mpi_built(void);
int tlbf_sweep_mpi_launched(void);

/* Run the sweep (at most once per process under MPI: it initializes and
 * finalizes MPI). Returns 0 when every unit ran (failed units are in
 * res->failed, each with its message); a negative code when the sweep itself
 * could not run (journal unreadable or of another signature, a worker that
 * could not be created, MPI failure), with what was finished kept in the
 * journal. */
int tlbf_sweep_run(long n_units, const tlbf_sweep_ops *ops, const tlbf_sweep_options *opt,
                   tlbf_sweep_result *res, tlbf_error *err);
void tlbf_sweep_result_free(tlbf_sweep_result *res);

/* ----------------------------------------------- parameter studies */

/* A Monte Carlo study of muscle parameters (docs/scaling.md, "Parameter
 * studies"), read from JSON: a base model, a motion, static optimization's
 * options, N samples, a seed and, per parameter (max_isometric_force,
 * optimal_fiber_length, tendon_slack_length), the distribution of a scale
 * factor drawn for each chosen muscle. Unit i is sample i: its factors come
 * from GSL's MT19937 seeded from (seed, i) alone, so a unit draws the same
 * model however the sweep runs; the unit runs tlbf_so_run on that model. */

/* A moment-arm study (docs/scaling.md) instead sweeps one coordinate of each
 * sampled model and reports per muscle its peak |r|, r at the range's middle
 * and its length range; its draws may also displace the path points of the
 * chosen muscles (path_point_offset, metres, one draw per point and axis). */

enum { TLBF_STUDY_MAX_PARAMETERS = 4, TLBF_STUDY_PATH_POINT_OFFSET = 3 };

typedef enum tlbf_study_kind {
    TLBF_STUDY_STATIC_OPTIMIZATION,
    TLBF_STUDY_MOMENT_ARMS
} tlbf_study_kind;

typedef struct tlbf_study_momentarms {
    char *coordinate; /* an independent rotational coordinate */
    double from_deg, to_deg;
    int steps; /* steps + 1 samples from from_deg to to_deg */
} tlbf_study_momentarms;

typedef enum tlbf_study_distribution {
    TLBF_STUDY_UNIFORM, /* a, b: the interval */
    TLBF_STUDY_NORMAL   /* a, b: mean and standard deviation, truncated to [lo, hi] */
} tlbf_study_distribution;

typedef struct tlbf_study_parameter {
    int which; /* 0 max_isometric_force, 1 optimal_fiber_length, 2 tendon_slack_length,
                  3 path_point_offset (metres, not a factor) */
    tlbf_study_distribution distribution;
    double a, b, lo, hi;
} tlbf_study_parameter;

typedef struct tlbf_study {
    char *source; /* the study path as given */
    char *name, *description, *model_path, *motion_path, *variant;
    tlbf_model_desc desc; /* the base model */
    tlbf_study_kind kind;
    tlbf_table motion; /* static optimization only */
    tlbf_so_options so;
    tlbf_study_momentarms ma;
    long samples;
    unsigned long seed;
    int n_drawn;  /* muscles whose parameters are drawn */
    int *drawn;   /* their description indices */
    int n_params; /* in the order the study lists them */
    tlbf_study_parameter params[TLBF_STUDY_MAX_PARAMETERS];
    int n_factors; /* n_params x n_drawn minus the offsets' row */
    int n_offsets; /* 3 per fixed or conditional path point of a drawn muscle, when
                      path_point_offset is drawn (moving points keep their functions) */
    int n_muscles; /* results per muscle: static optimization's muscles, in its order;
                      for moment arms every muscle, in description order */
    char **muscle_names;
} tlbf_study;

/* Read the study, the model and the motion; build the base model once to
 * check it. Errors name the file, the line and the element at fault. */
int tlbf_study_read(const char *path, tlbf_study *st, tlbf_notes *notes, tlbf_error *err);
void tlbf_study_free(tlbf_study *st);
const char *tlbf_study_parameter_name(int which);

long tlbf_study_units(const tlbf_study *st);
/* Values per unit: the draws (tlbf_study_draws), then per muscle activation
 * RMS, peak activation and peak force (3 x n_muscles), then frames, unmet
 * frames, worst residual; for moment arms per muscle peak |r|, r at the
 * middle of the range (m) and max l - min l (m), then the samples. */
int tlbf_study_unit_values(const tlbf_study *st);
/* Draws per unit: n_factors scale factors (parameter-major, n_drawn each)
 * then n_offsets path-point offsets (drawn muscle, point, axis). */
int tlbf_study_draws(const tlbf_study *st);
/* The draws of unit `unit` (tlbf_study_draws of them). */
int tlbf_study_draw(const tlbf_study *st, long unit, double *factors, tlbf_error *err);
/* The model of unit `unit`: the base with its factors applied (out is
 * initialized here; the caller frees it). */
int tlbf_study_model(const tlbf_study *st, long unit, tlbf_model_desc *out, tlbf_error *err);

void tlbf_study_sweep_ops(const tlbf_study *st, tlbf_sweep_ops *ops);
/* What a unit's numbers depend on (the study, model and motion files'
 * bytes), for the journal. buf of size >= 64. */
int tlbf_study_signature(const tlbf_study *st, char *buf, size_t size, tlbf_error *err);
/* study.csv (one row per unit, in unit order: factors, per-muscle results,
 * status) and summary.json (statistics over the units, failures). */
int tlbf_study_write(const tlbf_study *st, const tlbf_sweep_result *res, const char *dir,
                     tlbf_error *err);

/* --------------------------------------------------- posture scenarios */

/* A posture-prediction study read from JSON (docs/prediction.md): model and
 * variant, hand point, locked coordinates and reserves, targets (a list or a
 * grid), hand loads, the family parameter and its samples, QP solver and
 * search. Its work units are (target, load) pairs, unit = target * n_loads +
 * load; each unit traces the family from the initial posture, one QP per
 * sample, then searches the whole manifold from the best sample. */
typedef struct tlbf_posture_scenario {
    char *source; /* the scenario path as given */
    char *name, *description, *model_path, *variant, *figure_title;
    tlbf_model_desc desc; /* the model with the scenario's coordinates locked */
    tlbf_system *sys;
    tlbf_posture_options opt;
    int *reserves; /* opt.reserves points here */
    int n_targets;
    double *targets; /* 3 per target, ground frame (m) */
    int n_loads;
    double *loads; /* kg */
    double *q0;    /* initial posture (system coordinates, n) */
    double param_lo, param_hi;
    int samples;       /* of the family, >= 2 */
    char *param_label; /* for the figure and the summary */
    double search_step; /* first compass step (rad) */
    /* "reach" (tlbf reach): the trajectory model's options, speed terms in
     * system indices, and the figure's stick-figure points and plane */
    int has_reach;
    tlbf_reach_options reach;
    int *reach_coords;
    double *reach_weights;
    int n_figure_points;
    int figure_bodies[16];
    double figure_stations[16][3];
    int figure_plane[2]; /* ground axes of the figure's plane (0 x, 1 y, 2 z) */
    tlbf_reach_method reach_method; /* "reach.method" */
    tlbf_reach_r1_options reach_r1; /* "reach.R1" (speed terms: reach's) */
} tlbf_posture_scenario;

/* Read, build the system and check that every moving coordinate is spanned
 * by a muscle or carried by a reserve. Errors name the file, the line and
 * the element at fault. notes (may be NULL) gets the model's notes. */
int tlbf_posture_scenario_read(const char *path, tlbf_posture_scenario *sc, tlbf_notes *notes,
                               tlbf_error *err);
void tlbf_posture_scenario_free(tlbf_posture_scenario *sc);

long tlbf_posture_units(const tlbf_posture_scenario *sc);
/* Values per unit: 3 per sample (parameter, U, status), then the manifold
 * minimum: status, parameter, U, sampled parameter, sampled U, QPs spent,
 * and q (n). */
int tlbf_posture_unit_values(const tlbf_posture_scenario *sc);

/* The sweep ops of the scenario's units (sc must outlive the sweep). */
void tlbf_posture_sweep_ops(const tlbf_posture_scenario *sc, tlbf_sweep_ops *ops);

/* A signature of everything a unit's numbers depend on (the scenario file's
 * bytes and the model file's), for the journal. buf of size >= 64. */
int tlbf_posture_signature(const tlbf_posture_scenario *sc, char *buf, size_t size,
                           tlbf_error *err);

/* effort.csv, summary.json and the figure (<figure>.svg/.png) in dir from a
 * finished sweep's units (in unit order, so the files do not depend on how
 * the sweep ran). plot 0 leaves the figure out. */
int tlbf_posture_write(const tlbf_posture_scenario *sc, const tlbf_sweep_result *res,
                       const char *dir, int plot, tlbf_error *err);

/* reach.sto (q(t)), reach.csv (t, hand position, U), reach_summary.json
 * (the action, target error, iterations, first and last postures) and, with
 * plot and at least two figure points, <name>.svg/.png in dir. */
int tlbf_reach_write(const tlbf_posture_scenario *sc, const tlbf_reach_result *res,
                     const char *dir, int plot, tlbf_error *err);

/* R1's files in dir: reach_r1.sto (q(t)), reach_r1.csv (t, hand position, U,
 * U_s), reach_r1_summary.json (the action, errors at the end, first and last
 * postures and, when r3 is not NULL, the comparison: comparison_action is R1's
 * action on R3's knots, NAN when not computed) and, with plot, the figure
 * <name>.svg/.png with R1 and (r3 not NULL) R3 on it. r1 may hold fewer
 * samples than asked for (a run that stopped): what it has is written. */
int tlbf_reach_r1_write(const tlbf_posture_scenario *sc, const tlbf_reach_r1_result *r1,
                        const tlbf_reach_result *r3, double comparison_action, const char *dir,
                        int plot, tlbf_error *err);


#ifdef __cplusplus
}
#endif
#endif
