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

/* Declared by the static-optimization work (core/analysis/so*.c). */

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
