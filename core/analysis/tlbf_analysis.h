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

typedef struct tlbf_effort tlbf_effort;

typedef struct tlbf_effort_options {
    tlbf_qp_solver solver; /* TLBF_QP_SPHERE (default) */
    int physiology;        /* 1 (default): F_ii = active gain, passive counted;
                              0: F_ii = max isometric force, no passive */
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
    tlbf_qp_solver solver; /* TLBF_QP_SPHERE (default), TLBF_QP_ACTIVE_SET, TLBF_QP_IPOPT */
    tlbf_qp_options qp;   /* passed to the QP workspace */
    double t_from, t_to;  /* frames with t_from <= t <= t_to (defaults -/+INFINITY) */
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
    TLBF_MUSCLE_DYNAMICS_OPENSIM2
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

/* Declared by the posture work (core/analysis/posture*.c). */

#ifdef __cplusplus
}
#endif
#endif
