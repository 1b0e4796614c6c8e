/* tlbf_simbody.h - a self-contained C binding of Simbody 3.7.
 *
 * A builder assembles bodies, joints (with function-driven axes) and
 * coordinate couplings; tlbf_sb_build turns it into an immutable model
 * (a Simbody MultibodySystem). States are mutable and belong to one thread:
 * one model, many states (MuJoCo's mjModel/mjData split).
 *
 * Conventions (docs/math.md sec. 2): the equations of motion read
 *     M udot + b + g - Phi^T lambda = tau,   phi(q) = 0,
 * so g = dV/dq (the gravity load), b the Coriolis/centrifugal force, and
 * lambda has the framework's sign (Phi^T lambda = -G^T lambda_simbody).
 * All matrices are column-major with leading dimension = number of rows.
 * Ball and free joints use Euler angles (nq == nu); for them u is an angular
 * velocity, not qdot; Jacobians are with respect to u.
 *
 * No C++ type or exception crosses this header: every exception becomes a
 * TLBF_ESIMBODY error that says what the bridge was doing, with Simbody's own
 * text only as a one-line trailing clause. Simbody's console output is muted
 * while the bridge is inside Simbody. Nothing here prints, exits or aborts on
 * bad input. */
#ifndef TLBF_SIMBODY_H
#define TLBF_SIMBODY_H

#include "tlbf_base.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct tlbf_sb_builder tlbf_sb_builder;
typedef struct tlbf_sb_model tlbf_sb_model;
typedef struct tlbf_sb_state tlbf_sb_state;
typedef struct tlbf_sb_integrator tlbf_sb_integrator;

/* A rigid transform: rotation R (column-major 3x3) and position p. */
typedef struct tlbf_sb_transform {
    double R[9];
    double p[3];
} tlbf_sb_transform;

typedef enum tlbf_sb_joint_type {
    TLBF_SB_WELD = 0,
    TLBF_SB_PIN,       /* about z of the joint frame */
    TLBF_SB_UNIVERSAL, /* x, then new y */
    TLBF_SB_GIMBAL,    /* body-fixed x-y-z */
    TLBF_SB_BALL,      /* Euler angles */
    TLBF_SB_FREE,      /* Euler angles + translation */
    TLBF_SB_FUNCTION   /* OpenSim CustomJoint (the bridge's own Custom mobilizer:
                             Simbody 3.7's FunctionBased has a wrong HDot when a
                             rotation depends on another mobility; docs/bridge.md) */
} tlbf_sb_joint_type;

/* One axis of a function-based joint; the function is copied by the builder.
 * args[] are indices into the joint's own mobilities (0..n_mobilities). */
typedef struct tlbf_sb_axis {
    double axis[3];                /* in the joint's parent frame (F) */
    const tlbf_function *function; /* NULL: constant 0 */
    int n_args;
    int args[6];
} tlbf_sb_axis;

typedef struct tlbf_sb_joint {
    tlbf_sb_joint_type type;
    tlbf_sb_transform X_PF; /* joint frame F in the parent body */
    tlbf_sb_transform X_BM; /* joint frame M in the child body */
    int n_mobilities;       /* TLBF_SB_FUNCTION only (1..6) */
    tlbf_sb_axis axes[6];   /* TLBF_SB_FUNCTION only: 3 rotations then 3 translations */
} tlbf_sb_joint;

/* ------------------------------------------------------------- building */

int tlbf_sb_builder_create(const double gravity[3], tlbf_sb_builder **b, tlbf_error *err);
void tlbf_sb_builder_free(tlbf_sb_builder *b);

/* Reference only (tests): build TLBF_SB_FUNCTION joints with Simbody's own
 * MobilizedBody::FunctionBased instead of the bridge's mobilizer. Same
 * kinematics, but Simbody 3.7's HDot is wrong when a rotation function
 * depends on a mobility other than its own index (docs/bridge.md). */
int tlbf_sb_builder_use_simbody_function_based(tlbf_sb_builder *b, int enable);

/* Add a body on a joint to `parent` (0 = ground, else a returned index).
 * inertia: about the mass centre in body axes, Ixx Iyy Izz Ixy Ixz Iyz.
 * Returns the new body's index and the index of its first generalized
 * coordinate (its mobilities are contiguous in q and u). */
int tlbf_sb_add_body(tlbf_sb_builder *b, const char *name, double mass, const double mass_center[3],
                     const double inertia[6], int parent, const tlbf_sb_joint *joint,
                     int *body_index, int *first_q, tlbf_error *err);

/* Holonomic coupling q[dependent] - f(q[independent[0..n)]) = 0. All
 * couplings of a model become one Simbody constraint object; row order is
 * the order of these calls. */
int tlbf_sb_add_coupling(tlbf_sb_builder *b, int dependent_q, int n_independent,
                         const int *independent_q, const tlbf_function *f, tlbf_error *err);

/* Consume the builder (freed in every case) and realize the topology. */
int tlbf_sb_build(tlbf_sb_builder *b, tlbf_sb_model **m, tlbf_error *err);
void tlbf_sb_model_free(tlbf_sb_model *m);

int tlbf_sb_nq(const tlbf_sb_model *m);
int tlbf_sb_nu(const tlbf_sb_model *m);
int tlbf_sb_nconstraints(const tlbf_sb_model *m); /* rows of Phi */
int tlbf_sb_nbodies(const tlbf_sb_model *m);      /* including ground */
const char *tlbf_sb_body_name(const tlbf_sb_model *m, int body);
/* First generalized coordinate of a body's joint and how many it has (0 for
 * ground and welds). Returns TLBF_EINVAL for a bad index. */
int tlbf_sb_body_coordinates(const tlbf_sb_model *m, int body, int *first_q, int *nq);

/* ---------------------------------------------------------------- states */

/* A state at the model's default configuration (q = 0, u = 0, t = 0). */
int tlbf_sb_state_create(const tlbf_sb_model *m, tlbf_sb_state **s, tlbf_error *err);
int tlbf_sb_state_copy(const tlbf_sb_model *m, const tlbf_sb_state *src, tlbf_sb_state **dst,
                       tlbf_error *err);
void tlbf_sb_state_free(tlbf_sb_state *s);

int tlbf_sb_set_q(const tlbf_sb_model *m, tlbf_sb_state *s, const double *q, tlbf_error *err);
int tlbf_sb_set_u(const tlbf_sb_model *m, tlbf_sb_state *s, const double *u, tlbf_error *err);
int tlbf_sb_set_time(const tlbf_sb_model *m, tlbf_sb_state *s, double t, tlbf_error *err);
void tlbf_sb_get_q(const tlbf_sb_model *m, const tlbf_sb_state *s, double *q);
void tlbf_sb_get_u(const tlbf_sb_model *m, const tlbf_sb_state *s, double *u);
double tlbf_sb_get_time(const tlbf_sb_model *m, const tlbf_sb_state *s);

/* Satisfy the couplings by moving only the dependent coordinates:
 * q_dep = f(q_indep), then u_dep so that Phi u = 0 (System::project would
 * move the independent coordinates too). TLBF_EUNSUPPORTED when a dependent
 * is a ball/free angle, TLBF_EMAXITER for cyclic couplings. */
int tlbf_sb_project_couplings(const tlbf_sb_model *m, tlbf_sb_state *s, tlbf_error *err);

/* ----------------------------------------------------- dynamics queries */
/* Each call realizes the state to the stage it needs (cached by Simbody). */

int tlbf_sb_mass_matrix(const tlbf_sb_model *m, tlbf_sb_state *s, double *M, tlbf_error *err);
int tlbf_sb_coriolis(const tlbf_sb_model *m, tlbf_sb_state *s, double *b, tlbf_error *err);
int tlbf_sb_gravity(const tlbf_sb_model *m, tlbf_sb_state *s, double *g, tlbf_error *err);
/* phi(q) (nc), Phi = dphi/du (nc x nu), Phidot*u (nc). */
int tlbf_sb_constraint_errors(const tlbf_sb_model *m, tlbf_sb_state *s, double *phi,
                              tlbf_error *err);
int tlbf_sb_constraint_jacobian(const tlbf_sb_model *m, tlbf_sb_state *s, double *Phi,
                                tlbf_error *err);
int tlbf_sb_constraint_bias(const tlbf_sb_model *m, tlbf_sb_state *s, double *Phidot_u,
                            tlbf_error *err);

/* Simbody's own forward dynamics with applied generalized forces tau (nu):
 * udot (nu) and lambda (nc, framework sign); either output may be NULL. */
int tlbf_sb_forward_dynamics(const tlbf_sb_model *m, tlbf_sb_state *s, const double *tau,
                             double *udot, double *lambda, tlbf_error *err);

/* tau = M udot + b + g, ignoring constraints (OpenSim's inverse dynamics). */
int tlbf_sb_inverse_dynamics(const tlbf_sb_model *m, tlbf_sb_state *s, const double *udot,
                             double *tau, tlbf_error *err);

/* qdot = N(q) u for the given u (NULL: the state's u). Differs from u only
 * for ball and free joints (Euler-angle rates from angular velocity). */
int tlbf_sb_qdot(const tlbf_sb_model *m, tlbf_sb_state *s, const double *u, double *qdot,
                 tlbf_error *err);

/* Station Jacobian (3 x nu) of a point fixed on `body` (body-frame coordinates)
 * and its bias Jdot*u (3); either output may be NULL. */
int tlbf_sb_station_jacobian(const tlbf_sb_model *m, tlbf_sb_state *s, int body,
                             const double station[3], double *J, double *Jdot_u, tlbf_error *err);
/* Frame Jacobian (6 x nu, angular rows first) of the frame on `body` at
 * `station`, and its bias (6). */
int tlbf_sb_frame_jacobian(const tlbf_sb_model *m, tlbf_sb_state *s, int body,
                           const double station[3], double *J, double *Jdot_u, tlbf_error *err);

/* Ground-frame pose of a body; station position and velocity in ground. */
int tlbf_sb_body_pose(const tlbf_sb_model *m, tlbf_sb_state *s, int body, tlbf_sb_transform *X_GB,
                      tlbf_error *err);
int tlbf_sb_station_position(const tlbf_sb_model *m, tlbf_sb_state *s, int body,
                             const double station[3], double p[3], tlbf_error *err);
int tlbf_sb_station_velocity(const tlbf_sb_model *m, tlbf_sb_state *s, int body,
                             const double station[3], double v[3], tlbf_error *err);

/* Kinetic and gravitational potential energy. */
int tlbf_sb_energy(const tlbf_sb_model *m, tlbf_sb_state *s, double *kinetic, double *potential,
                   tlbf_error *err);

/* Simbody's realize(Acceleration) with zero applied force: the reference cost
 * the benchmarks compare with. */
int tlbf_sb_realize_acceleration(const tlbf_sb_model *m, tlbf_sb_state *s, tlbf_error *err);

/* ----------------------------------------------------------- integration */

/* Applied generalized forces, called at every dynamics evaluation. `view`
 * is the integrator's current state, realized through Velocity: every query
 * above that needs no more than Velocity may be called on it. tau (nu) comes
 * zeroed. A non-zero return stops the integration with that code. */
typedef int (*tlbf_sb_force_fn)(void *user, const tlbf_sb_model *m, tlbf_sb_state *view,
                                double *tau);

typedef struct tlbf_sb_integrator_options {
    double accuracy;             /* relative accuracy, e.g. 1e-8 */
    double constraint_tolerance; /* projection tolerance; 0 = accuracy */
    double max_step;             /* 0 = unlimited */
} tlbf_sb_integrator_options;

/* Integrate s (the integrator keeps its own copy; s is written back after
 * every step_to, so s must outlive the integrator) with Simbody's
 * Runge-Kutta-Merson and constraint projection; steps end exactly at the
 * requested times. The couplings are first satisfied by moving only the
 * dependent coordinates (tlbf_sb_project_couplings; s is updated). force may
 * be NULL (no actuation). Forces set on s by
 * tlbf_sb_forward_dynamics are not applied. Thread-safe: integrators of one
 * model may run on different threads (each with its own state). */
int tlbf_sb_integrator_create(const tlbf_sb_model *m, tlbf_sb_state *s,
                              const tlbf_sb_integrator_options *opt, tlbf_sb_force_fn force,
                              void *user, tlbf_sb_integrator **it, tlbf_error *err);
/* Advance to time t (>= current time); afterwards s holds the state at t.
 * After any failure (callback error, Simbody error) the integrator refuses
 * further steps: create a new one. */
int tlbf_sb_integrator_step_to(tlbf_sb_integrator *it, double t, tlbf_error *err);
/* Steps taken and dynamics evaluations so far. */
void tlbf_sb_integrator_stats(const tlbf_sb_integrator *it, long *steps, long *evaluations);
void tlbf_sb_integrator_free(tlbf_sb_integrator *it);

/* Auxiliary states: n_z first-order continuous variables z (muscle
 * activations and fibre lengths, docs/forward.md) integrated with q and u by
 * the same integrator, under one error control (Simbody's z, unit weights,
 * relative to max(|z|, 1) as Simbody does). The callback gets z at the
 * state being evaluated and returns the applied generalized forces tau (nu,
 * zeroed) and the rates zdot (n_z, zeroed); like tlbf_sb_force_fn otherwise.
 * A non-finite tau or zdot stops the integration (TLBF_ENUMERIC). */
typedef int (*tlbf_sb_aux_fn)(void *user, const tlbf_sb_model *m, tlbf_sb_state *view,
                              const double *z, double *tau, double *zdot);

/* As tlbf_sb_integrator_create, with n_z >= 1 auxiliary states starting at
 * z0 (n_z, finite). Read z with tlbf_sb_integrator_get_z (s gets q, u
 * and t back as with tlbf_sb_integrator_create). */
int tlbf_sb_integrator_create_aux(const tlbf_sb_model *m, tlbf_sb_state *s,
                                  const tlbf_sb_integrator_options *opt, int n_z,
                                  const double *z0, tlbf_sb_aux_fn fn, void *user,
                                  tlbf_sb_integrator **it, tlbf_error *err);
/* The auxiliary states at the integrator's current time (n_z of them; none
 * for an integrator without). */
int tlbf_sb_integrator_get_z(const tlbf_sb_integrator *it, double *z, tlbf_error *err);

/* ------------------------------------------------------------ cable paths */

/* Simbody's CablePath as the second path engine, with the same contract as
 * tlbf_wrap_path_solve (tlbf_base.h: ground-frame points and surface poses
 * in; length, unit-tension forces and contacts out). A tlbf_sb_paths owns
 * its own Simbody System, separate from any tlbf_sb_model, and keeps
 * per-path solver state: it is not thread-safe, make one per thread
 * (docs/paths.md). Results do not depend on the order of evaluations. */
typedef struct tlbf_sb_paths tlbf_sb_paths;

int tlbf_sb_paths_create(int n_surfaces, const tlbf_wrap_surface *surfaces, int n_paths,
                         const tlbf_path_layout *layouts, tlbf_sb_paths **paths,
                         tlbf_error *err);
void tlbf_sb_paths_free(tlbf_sb_paths *paths);
int tlbf_sb_paths_solve(tlbf_sb_paths *paths, int path, const tlbf_path_input *in,
                        tlbf_path_solution *out, tlbf_error *err);

#ifdef __cplusplus
}
#endif
#endif
