/* tlbf_dynamics.h - a model description compiled into a Simbody system and
 * the analyses on it that need nothing but the dynamics: the compiled system
 * and its queries, the dynamics self-check, inverse dynamics over a motion,
 * the muscles and their paths (lengths, moment arms, forces). */
#ifndef TLBF_DYNAMICS_H
#define TLBF_DYNAMICS_H

#include "tlbf_base.h"
#include "tlbf_io.h"
#include "tlbf_model.h"
#include "tlbf_simbody.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ================================================================== */
/* the compiled system */
/* ================================================================== */

/* a model description compiled into a Simbody system.
 *
 * The system's generalized coordinates are the model's unlocked coordinates,
 * in the order of the description (for the shipped shoulder: the chapter's
 * q1..q13). Locked coordinates are compiled out (their joint axes become
 * constants at the default value). Every array below is in this order, and
 * body arguments are description body indices: the system maps both to
 * Simbody's own numbering, which the caller never sees.
 *
 * Like tlbf_simbody.h: an immutable system, mutable states (one per thread).
 * Equations of motion: M udot + b + g - Phi^T lambda = tau (docs/math.md sec. 2). */

typedef struct tlbf_system tlbf_system;
typedef struct tlbf_state tlbf_state;

/* Validate and compile; the system keeps its own copy of the description. */
int tlbf_system_build(const tlbf_model_desc *d, tlbf_system **sys, tlbf_error *err);
void tlbf_system_free(tlbf_system *sys);

const tlbf_model_desc *tlbf_system_desc(const tlbf_system *sys);
const tlbf_sb_model *tlbf_system_sb(const tlbf_system *sys);

int tlbf_system_n(const tlbf_system *sys);  /* generalized coordinates */
int tlbf_system_nc(const tlbf_system *sys); /* constraint rows m_C */
/* Description index of system coordinate i; system index of a description
 * coordinate (-1 if locked); by name (-1 if unknown or locked). */
int tlbf_system_coordinate_desc(const tlbf_system *sys, int i);
int tlbf_system_coordinate_of_desc(const tlbf_system *sys, int desc_index);
int tlbf_system_find_coordinate(const tlbf_system *sys, const char *name);
const char *tlbf_system_coordinate_name(const tlbf_system *sys, int i);
/* 1 if every joint is conservative under gravity alone (no actuation): all
 * models are; kept for models with springs later. */
int tlbf_system_is_conservative(const tlbf_system *sys);

/* Notes the compiler made (couplings dropped because their dependent is
 * locked, locked independents held constant, kinematic-only bodies). */
const tlbf_notes *tlbf_system_notes(const tlbf_system *sys);
/* 1 if system coordinate i is the dependent of a coupling. */
int tlbf_system_coordinate_is_dependent(const tlbf_system *sys, int i);
/* Description coupling behind constraint row `row` (-1 if out of range). */
int tlbf_system_constraint_coupling(const tlbf_system *sys, int row);
/* Kinematic-only bodies (docs/system.md): massless bodies moved only by
 * couplings (OpenSim's moving muscle points), left out of the dynamics. Their
 * poses, station positions and station/frame Jacobians are available; the
 * Jacobian bias Jdot*u is not (pass NULL). */
int tlbf_system_body_is_kinematic(const tlbf_system *sys, int body);
int tlbf_system_n_kinematic_bodies(const tlbf_system *sys);

/* ---------------------------------------------------------------- states */

/* A state at the description's default coordinate values and speeds, with
 * dependent coordinates set from their couplings. */
int tlbf_state_create(const tlbf_system *sys, tlbf_state **st, tlbf_error *err);
void tlbf_state_free(tlbf_state *st);
int tlbf_state_copy(const tlbf_system *sys, const tlbf_state *src, tlbf_state *dst,
                    tlbf_error *err);

int tlbf_state_set_q(const tlbf_system *sys, tlbf_state *st, const double *q, tlbf_error *err);
int tlbf_state_set_u(const tlbf_system *sys, tlbf_state *st, const double *u, tlbf_error *err);
int tlbf_state_set_time(const tlbf_system *sys, tlbf_state *st, double t, tlbf_error *err);
void tlbf_state_get_q(const tlbf_system *sys, const tlbf_state *st, double *q);
void tlbf_state_get_u(const tlbf_system *sys, const tlbf_state *st, double *u);
double tlbf_state_get_time(const tlbf_system *sys, const tlbf_state *st);

/* Set every dependent coordinate (and speed) from the couplings, keeping the
 * independent ones exactly (Simbody's project() would move them). */
int tlbf_state_assemble(const tlbf_system *sys, tlbf_state *st, tlbf_error *err);

/* A new state holding a copy of src. */
int tlbf_state_clone(const tlbf_system *sys, const tlbf_state *src, tlbf_state **dst,
                     tlbf_error *err);
/* Values and speeds of EVERY description coordinate (desc order, n_coords):
 * system coordinates from the state, locked ones at default_value (speed 0),
 * kinematic-only ones from their couplings. Either output may be NULL. */
int tlbf_state_desc_q(const tlbf_system *sys, tlbf_state *st, double *q_desc, double *u_desc);

/* --------------------------------------------------------------- queries */

int tlbf_mass_matrix(const tlbf_system *sys, tlbf_state *st, double *M, tlbf_error *err);
int tlbf_coriolis(const tlbf_system *sys, tlbf_state *st, double *b, tlbf_error *err);
int tlbf_gravity(const tlbf_system *sys, tlbf_state *st, double *g, tlbf_error *err);
int tlbf_constraint_errors(const tlbf_system *sys, tlbf_state *st, double *phi, tlbf_error *err);
int tlbf_constraint_jacobian(const tlbf_system *sys, tlbf_state *st, double *Phi, tlbf_error *err);
int tlbf_constraint_bias(const tlbf_system *sys, tlbf_state *st, double *Phidot_u, tlbf_error *err);
int tlbf_forward_dynamics(const tlbf_system *sys, tlbf_state *st, const double *tau, double *udot,
                          double *lambda, tlbf_error *err);
int tlbf_inverse_dynamics(const tlbf_system *sys, tlbf_state *st, const double *udot, double *tau,
                          tlbf_error *err);
int tlbf_station_jacobian(const tlbf_system *sys, tlbf_state *st, int body, const double station[3],
                          double *J, double *Jdot_u, tlbf_error *err);
int tlbf_frame_jacobian(const tlbf_system *sys, tlbf_state *st, int body, const double station[3],
                        double *J, double *Jdot_u, tlbf_error *err);
int tlbf_body_pose(const tlbf_system *sys, tlbf_state *st, int body, tlbf_sb_transform *X_GB,
                   tlbf_error *err);
int tlbf_station_position(const tlbf_system *sys, tlbf_state *st, int body, const double station[3],
                          double p[3], tlbf_error *err);
int tlbf_energy(const tlbf_system *sys, tlbf_state *st, double *kinetic, double *potential,
                tlbf_error *err);

/* ----------------------------------------------------------- integration */

/* Applied generalized forces (n, zeroed on entry), evaluated at every
 * dynamics evaluation; `view` is the integrator's current state (realized
 * through Velocity). Non-zero return stops the integration. */
typedef int (*tlbf_force_fn)(void *user, const tlbf_system *sys, tlbf_state *view, double *tau);

typedef struct tlbf_integrator tlbf_integrator;
int tlbf_integrator_create(const tlbf_system *sys, tlbf_state *st,
                           const tlbf_sb_integrator_options *opt, tlbf_force_fn force, void *user,
                           tlbf_integrator **it, tlbf_error *err);
int tlbf_integrator_step_to(tlbf_integrator *it, double t, tlbf_error *err);
void tlbf_integrator_stats(const tlbf_integrator *it, long *steps, long *evaluations);
void tlbf_integrator_free(tlbf_integrator *it);

/* With auxiliary states z (n_z >= 1, from z0): integrated with q and u by
 * the same integrator under one error control (tlbf_sb_integrator_create_aux).
 * The callback gets z at the evaluated state and fills tau (n, zeroed) and
 * zdot (n_z, zeroed). Read z after a step_to with tlbf_integrator_get_z. */
typedef int (*tlbf_aux_force_fn)(void *user, const tlbf_system *sys, tlbf_state *view,
                                 const double *z, double *tau, double *zdot);
int tlbf_integrator_create_aux(const tlbf_system *sys, tlbf_state *st,
                               const tlbf_sb_integrator_options *opt, int n_z, const double *z0,
                               tlbf_aux_force_fn fn, void *user, tlbf_integrator **it,
                               tlbf_error *err);
int tlbf_integrator_get_z(const tlbf_integrator *it, double *z, tlbf_error *err);

/* ------------------------------------------------------------ run limits */

/* Bounds on the work one simulation may do (docs/limits.md). Each default is
 * far above what a normal run needs (the shipped Fig. 7 scenario takes 160
 * steps and 150 rows per variant, a 1 s check of the shoulder 2,600 steps),
 * so only a run that could not finish in
 * reasonable time meets one; it then stops with TLBF_EMAXITER, keeps what it
 * wrote, and the message names the bound and how to raise it. */
#define TLBF_DEFAULT_MAX_STEPS 10000000L     /* integrator steps: minutes of work at 13 dof */
#define TLBF_DEFAULT_MAX_ROWS 1000000L       /* output rows: about 1e2 MB per .sto file */
#define TLBF_DEFAULT_MAX_WALL_SECONDS 3600.0 /* wall-clock seconds of one run */
/* Simulated durations beyond this (28 h) are not a musculoskeletal motion. */
#define TLBF_MAX_DURATION 1e5

/* Where a long run is, for a progress display (the library never prints:
 * the CLI does, from a tlbf_progress_fn). */
typedef struct tlbf_progress {
    const char *what;    /* "variant 'constrained'", "energy drift simulation" */
    double t, t_end;     /* simulated time reached, and the end (s) */
    double wall_seconds; /* since the run started */
    double rate;         /* simulated seconds per wall second so far */
    double seconds_left; /* (t_end - t) / rate; INFINITY while rate is 0 */
} tlbf_progress;
/* p and p->what are valid during the call only. */
typedef void (*tlbf_progress_fn)(void *user, const tlbf_progress *p);

/* "what: t = 0.52 of 1 s (52%), 0.26 simulated s per s, about 2 s left" */
void tlbf_progress_format(const tlbf_progress *p, char *buf, size_t size);

typedef struct tlbf_run_limits {
    long max_steps;            /* <= 0: TLBF_DEFAULT_MAX_STEPS */
    long max_rows;             /* <= 0: TLBF_DEFAULT_MAX_ROWS (enforced by the drivers) */
    double max_wall_seconds;   /* <= 0: TLBF_DEFAULT_MAX_WALL_SECONDS */
    tlbf_progress_fn progress; /* NULL: no reports */
    void *progress_user;
    double progress_interval; /* wall seconds between reports; <= 0: 1 s */
} tlbf_run_limits;

/* Replace the non-positive fields of lim by the defaults. */
void tlbf_run_limits_resolve(tlbf_run_limits *lim);

/* Bound the integrator's work from now on (lim NULL: the defaults; the
 * integrator starts with them): steps taken since creation and wall time
 * since this call; `what` (copied) and t_end label the progress reports and
 * messages. A step_to that meets a bound returns TLBF_EMAXITER with a message
 * naming it; the integrator is then spent, the state holds the last step. */
int tlbf_integrator_set_limits(tlbf_integrator *it, const tlbf_run_limits *lim, const char *what,
                               double t_end, tlbf_error *err);

/* ================================================================== */
/* the dynamics self-check */
/* ================================================================== */

/* the dynamics self-check of a compiled system (`tlbf check`).
 *
 * At N random states (seeded; each independent coordinate uniform in its
 * range, dependents assembled from the couplings, speeds uniform in [-1, 1]
 * rad/s or m/s then assembled) it measures:
 *
 *  1. kkt_residual_max: for a random tau (uniform in [-1, 1] times
 *     max(1, |g|_inf)), Simbody's own forward dynamics gives udot_sb and
 *     lambda_sb; they are put into the saddle-point system of docs/math.md sec. 2,
 *     A x = r with A = [M -Phi^T; Phi 0], r = [tau-b-g; -Phidot u], built from
 *     the bridge's M, b, g, Phi, Phidot u. The figure is the normwise relative
 *     residual |A x_sb - r|_inf / (|A|_inf |x_sb|_inf + |r|_inf): rounding
 *     level exactly when the two agree, whatever the conditioning of A.
 *     Also reported (not checked): the forward errors of the LAPACKE solution
 *     of A x = r against Simbody's, kkt_udot_max =
 *     |udot_kkt - udot_sb|_inf / max(|udot_sb|_inf, 1e-12) and likewise
 *     kkt_lambda_max; they grow with cond(A) (MoBL's 1e-4 kg phantom bodies
 *     give 3e-10 while the residual stays at 1e-16).
 *  2. jacobian_fd_error_max: central finite differences (step fd_step) of the
 *     mass-centre station of every body and of the constraint errors phi,
 *     coordinate by coordinate, against the station Jacobian and Phi:
 *     max |J - J_fd| / max(1, |J|_max). Columns of ball/free rotation
 *     coordinates (u is an angular velocity there, not qdot) are skipped.
 *  3. energy_drift_rel and constraint_drift_max: a simulation of `duration`
 *     seconds without actuation from the first random state (integrator
 *     accuracy `accuracy`), sampled every duration/200 s:
 *     energy_drift_rel = max_t |E(t) - E(0)| / max(|E(0)|, KE_max, 1e-12 J),
 *     E = kinetic + gravitational potential, KE_max the largest kinetic energy
 *     seen; constraint_drift_max = max_t |phi(t)|_inf. The energy figure is
 *     only computed for conservative systems.
 *
 * A figure above its tolerance makes tlbf_check_run return TLBF_ETOLERANCE
 * (the result is filled in every case). */

typedef struct tlbf_check_options {
    int samples;                 /* random states (default 10) */
    unsigned long seed;          /* default 1 */
    double duration;             /* simulated seconds (default 1; 0 = no simulation; at most
                                   TLBF_MAX_DURATION) */
    double accuracy;             /* integrator accuracy (default 1e-8) */
    double constraint_tolerance; /* integrator projection tolerance (default 1e-10) */
    double fd_step;              /* finite-difference step (default 1e-6) */
    double tol_kkt;              /* default 1e-10 */
    double tol_jacobian;         /* default 1e-6 (central differences at 1e-6) */
    double tol_energy;           /* default 1e-5 */
    double tol_constraint;       /* default 1e-8 */
    tlbf_run_limits limits;      /* bounds and progress of the simulation (zero: defaults) */
} tlbf_check_options;

typedef struct tlbf_check_result {
    int n, nc, dof; /* coordinates, constraint rows, n - nc */
    int samples;
    double kkt_residual_max;
    double kkt_udot_max; /* forward errors of the LAPACKE solve (informative) */
    double kkt_lambda_max;
    double jacobian_fd_error_max;
    double station_fd_error_max; /* its two parts */
    double constraint_fd_error_max;
    int fd_columns_skipped; /* ball/free rotation columns */
    int conservative;
    double energy_drift_rel;     /* NaN when not computed */
    double constraint_drift_max; /* NaN when not simulated */
    double energy_initial;       /* E(0), J */
    double kinetic_max;          /* J */
    double sim_duration;
    long sim_steps;
    double sim_seconds; /* wall-clock time of the simulation */
    int pass_kkt, pass_jacobian, pass_energy, pass_constraint;
    int passed; /* all four */
} tlbf_check_result;

void tlbf_check_defaults(tlbf_check_options *opt);

/* Run the check (opt NULL = defaults). Returns 0 when every figure is within
 * its tolerance, TLBF_ETOLERANCE (message naming the figures) when one is
 * not, another code when a query failed. */
int tlbf_check_run(const tlbf_system *sys, const tlbf_check_options *opt, tlbf_check_result *res,
                   tlbf_error *err);

/* ================================================================== */
/* inverse dynamics */
/* ================================================================== */

/* inverse dynamics over a motion, as OpenSim's
 * InverseDynamicsTool does it (OpenSim 4, InverseDynamicsTool::run):
 *
 *   1. read the coordinates (.mot/.sto); degrees become radians for the
 *      rotational coordinates when the header says inDegrees=yes;
 *   2. when a cut-off is given: pad the motion by half its length at each end
 *      (Storage::pad: reflected and negated, keeping value and slope),
 *      resample it on a uniform grid of the smallest time step when the steps
 *      are not uniform (Storage::resample, quintic splines), and low-pass it
 *      with OpenSim's 3rd-order Butterworth IIR filter run forward and
 *      backward (Signal::LowpassIIR: zero phase, effectively 6th order);
 *   3. fit a quintic interpolating spline to every coordinate
 *      (GCVSplineSet(5, ...) with zero error variance) and take q, qdot and
 *      qddot from the spline and its derivatives;
 *   4. tau = M qddot + b + g at every sample of the (padded, resampled)
 *      grid inside the motion's time range, constraints ignored, muscles
 *      excluded (InverseDynamicsSolver, forces_to_exclude = Muscles).
 *
 * Output: one column per system coordinate, named <coordinate>_moment
 * (rotational) or <coordinate>_force (translational), as OpenSim names them.
 * Differences from OpenSim are in docs/validation.md. */

/* ------------------------------------------------------ signal processing */

/* Signal::Pad: x (n) becomes out (n + 2 pad): `pad` points before and after,
 * reflected about the end points and negated (out = 2 x[0] - x[j]), so the
 * padded signal keeps the end values and slopes. 0 <= pad < n. */
int tlbf_signal_pad(int n, const double *x, int pad, double *out, tlbf_error *err);

/* Signal::LowpassIIR: 3rd-order Butterworth low-pass (bilinear transform,
 * pre-warped cut-off fc in Hz, sample interval dt s) applied forward, then
 * backward. As OpenSim's, the recursion starts from the first three samples
 * copied unfiltered. fc >= fs/2 is lowered to 0.49 fs like OpenSim does.
 * y may not alias x. n >= 4. */
int tlbf_signal_lowpass_iir(double dt, double fc, int n, const double *x, double *y,
                            tlbf_error *err);

/* Natural quintic interpolating spline: the limit of Woltring's GCVSPL
 * smoothing spline (half order 3) at zero error variance, which is what
 * OpenSim's GCVSpline(5, ..., errorVariance = 0) fits. Natural end
 * conditions f''' = f'''' = 0. Stored as a quintic per interval. */
typedef struct tlbf_quintic_spline {
    int n;     /* knots */
    double *x; /* n knots */
    double *c; /* (n-1) x 6 Taylor coefficients about each interval's midpoint */
    long work; /* B-spline evaluations and interval steps of the fit (2n + 3): the
                     * count tests use to show a fit is O(n) */
} tlbf_quintic_spline;

/* n >= 6 strictly increasing knots (B-spline collocation, banded solve
 * through LAPACKE_dgbsv); O(n) time and memory. */
int tlbf_quintic_spline_fit(tlbf_quintic_spline *s, int n, const double *x, const double *y,
                            tlbf_error *err);
/* Value (deriv 0) or derivative of order 1..5 at t; beyond the knots the end
 * pieces are extended. */
double tlbf_quintic_spline_eval(const tlbf_quintic_spline *s, double t, int deriv);
void tlbf_quintic_spline_free(tlbf_quintic_spline *s);

/* ------------------------------------------------ motion to kinematics */

typedef struct tlbf_invdyn_options {
    double lowpass_hz;  /* cut-off frequency; <= 0 or NaN: no filtering; at or above the
                         * Nyquist frequency of the resampled motion: TLBF_EINVAL */
    const char *source; /* motion file name for messages (NULL: the table's name) */
} tlbf_invdyn_options;

/* Coordinate trajectories on the output grid, row-major [k * n_coords + i]. */
typedef struct tlbf_kinematics {
    int n_times;
    int n_coords;
    double *time;
    double *q, *qd, *qdd;
    long work; /* spline work of every fit and resampling sweep: O(rows) */
} tlbf_kinematics;

void tlbf_kinematics_free(tlbf_kinematics *k);

/* Steps 1-3 for the columns `columns[0..n)` of `motion`; `rotational[i]`
 * says whether column i is an angle (converted from degrees when the motion
 * is in degrees). */
int tlbf_invdyn_kinematics(const tlbf_table *motion, int n, const int *columns,
                           const int *rotational, const tlbf_invdyn_options *opt,
                           tlbf_kinematics *kin, tlbf_error *err);

/* --------------------------------------------------- inverse dynamics */

/* The whole tool: matches the system's coordinates to the motion's columns
 * by name (an unlocked coordinate missing from the motion is an error naming
 * every missing one; a locked coordinate the motion moves away from its
 * locked value is an error; a coordinate value that is not finite or beyond
 * 1e6 is an error naming the file line (motion->line) and column; columns
 * the model does not use are reported in `notes`), then fills `out` (initialized here; caller frees) with the
 * generalized forces. notes may be NULL. */
int tlbf_invdyn_run(const tlbf_system *sys, const tlbf_table *motion,
                    const tlbf_invdyn_options *opt, tlbf_table *out, tlbf_notes *notes,
                    tlbf_error *err);

/* ================================================================== */
/* muscles and paths */
/* ================================================================== */

/* The model's muscles compiled against a system (docs/paths.md, "Moment
 * arms, the constraint manifold and continuity"): at a configuration, each
 * muscle's path length l (r of them), the path Jacobian L = dl/du (r x n,
 * exact: the unit-tension forces of the path engine mapped through one frame
 * Jacobian per body), ldot = L u, the moment arms along the constraint
 * manifold -(L E), and the musculotendon forces with the generalized force
 * -L^T f they produce. Matrices are column-major like every matrix here
 * (L[i + r*j]: muscle i, coordinate j). For pin and custom-joint coordinates
 * u = qdot, so L = dl/dq and -L's rows are the moment arms.
 *
 * A tlbf_muscle_set holds all its workspaces (sized at create: no allocation
 * per evaluation) and the path engine's solver state: one per thread. The
 * results of the last path evaluation (contacts, polylines) are kept in it.
 * struct tlbf_muscle and struct tlbf_muscle_eval are muscles/tlbf_muscle.h's. */

typedef enum tlbf_path_engine {
    TLBF_PATHS_ANALYTIC = 0, /* muscles/: OpenSim's wrap semantics (the default) */
    TLBF_PATHS_SIMBODY       /* Simbody's CablePath geodesics (tlbf_sb_paths) */
} tlbf_path_engine;

/* "analytic" / "simbody"; NULL for no such engine. */
const char *tlbf_path_engine_name(tlbf_path_engine e);
/* The engine of that name, or -1. */
int tlbf_path_engine_from_name(const char *name);

typedef struct tlbf_muscle_set tlbf_muscle_set;
struct tlbf_muscle;
struct tlbf_muscle_eval;

/* Every muscle of the system's description, in description order. Errors
 * (a muscle parameter out of range, a class tlbf does not model, a wrap
 * object of non-positive size, a path point on a missing body, a path with
 * fewer than two points) name the model file, the line and the element. */
int tlbf_muscle_set_create(const tlbf_system *sys, tlbf_path_engine engine,
                           tlbf_muscle_set **set, tlbf_error *err);
void tlbf_muscle_set_free(tlbf_muscle_set *set);

int tlbf_muscle_set_count(const tlbf_muscle_set *set); /* r */
tlbf_path_engine tlbf_muscle_set_engine(const tlbf_muscle_set *set);
const tlbf_system *tlbf_muscle_set_system(const tlbf_muscle_set *set);
/* Muscle i's description (names, class, parameters, points, wraps) and its
 * compiled model; NULL when i is out of range. */
const tlbf_muscle_desc *tlbf_muscle_set_desc(const tlbf_muscle_set *set, int i);
const struct tlbf_muscle *tlbf_muscle_set_muscle(const tlbf_muscle_set *set, int i);
/* Muscle index by name, -1 when absent. */
int tlbf_muscle_set_find(const tlbf_muscle_set *set, const char *name);

/* Where a muscle set takes the body poses and frame Jacobians its paths
 * need (docs/paths.md, "Speed"). TREE composes them in C from the
 * description's joints, once per evaluation for every body a path depends
 * on, without realizing Simbody (the default wherever every such joint is a
 * weld, pin, universal, gimbal or custom joint, whose u are qdot). SIMBODY
 * asks Simbody for each body's frame Jacobian (the route for ball and free
 * joints, and the reference the tree route is tested against). */
typedef enum tlbf_muscle_kinematics {
    TLBF_MUSCLE_KINEMATICS_TREE = 0,
    TLBF_MUSCLE_KINEMATICS_SIMBODY
} tlbf_muscle_kinematics;
/* Selects the route; TLBF_EUNSUPPORTED (naming the joint) when TREE cannot
 * serve this model. */
int tlbf_muscle_set_use_kinematics(tlbf_muscle_set *set, tlbf_muscle_kinematics k,
                                   tlbf_error *err);
tlbf_muscle_kinematics tlbf_muscle_set_kinematics(const tlbf_muscle_set *set);

/* What `tlbf info` lists per muscle. Strings point into the description. */
typedef struct tlbf_muscle_summary {
    const char *name;
    const char *class_name;
    double max_isometric_force, optimal_fiber_length, tendon_slack_length;
    double pennation_angle, max_contraction_velocity;
    int n_points;      /* listed path points */
    int n_conditional; /* of which conditional */
    int n_moving;      /* of which moving (functions of coordinates) */
    int n_wraps;       /* active wraps the engine sees */
    const char *first_body, *last_body; /* origin and insertion bodies */
} tlbf_muscle_summary;
int tlbf_muscle_set_summary(const tlbf_muscle_set *set, int i, tlbf_muscle_summary *out,
                            tlbf_error *err);

/* ------------------------------------------------------------- paths */

/* At the state's configuration (and speeds, for ldot): lengths (r), L (r x n)
 * and ldot = L u (r). Any output may be NULL (length only is cheapest: no
 * Jacobian). A path the engine cannot solve is an error naming the muscle
 * (the first such); the other muscles are still evaluated and their
 * entries valid, the failed ones' are NaN (tlbf_muscle_path_solved). */
int tlbf_muscle_paths(tlbf_muscle_set *set, tlbf_state *st, double *length, double *L,
                      double *ldot, tlbf_error *err);

/* Independent coordinates (p = n - nc): the system coordinates that are not
 * the dependent of a coupling, in system order. */
int tlbf_muscle_set_n_independent(const tlbf_muscle_set *set);
/* System index of independent coordinate k (-1 if out of range). */
int tlbf_muscle_set_independent(const tlbf_muscle_set *set, int k);

/* E (n x p): the basis of the constraint null space (Phi E = 0) whose rows
 * on the independent coordinates are the identity, E_dep = -Phi_dep^-1
 * Phi_ind (docs/math.md sec. 5.3). The identity when nc = 0. */
int tlbf_muscle_set_constraint_basis(tlbf_muscle_set *set, tlbf_state *st, double *E,
                                     tlbf_error *err);

/* Moment arms along the constraint manifold (r x p): -(L E), the total
 * derivative of -l about each independent coordinate with the dependents
 * moving with the couplings. For an unconstrained model, -L. length (r) may
 * be NULL. Unsolved paths as tlbf_muscle_paths (NaN rows, the error). */
int tlbf_muscle_moment_arms(tlbf_muscle_set *set, tlbf_state *st, double *length,
                            double *moment_arm, tlbf_error *err);

/* From the last tlbf_muscle_paths / tlbf_muscle_moment_arms: muscle i's
 * contact flag per active wrap (n_wraps of the summary); the path's
 * structure as a bit mask (bit k < 32: wrap k touches; bit 32 + c: its c-th
 * conditional point is in the path), what the continuity rule compares; and
 * its polyline (n points of 3, in ground). */
const int *tlbf_muscle_path_contacts(const tlbf_muscle_set *set, int i, int *n_wraps);
unsigned long long tlbf_muscle_path_contact_mask(const tlbf_muscle_set *set, int i);
const double *tlbf_muscle_path_polyline(const tlbf_muscle_set *set, int i, int *n_points);
/* Draw arc_samples (1..TLBF_MUSCLE_MAX_ARC_SAMPLES) points inside each arc of
 * the analytic engine's polylines from now on (default TLBF_WRAP_ARC_SAMPLES):
 * pictures want the polyline's length to match the path's (docs/views.md).
 * Reallocates the polyline buffers: call it once, not per evaluation. */
#define TLBF_MUSCLE_MAX_ARC_SAMPLES 100000
int tlbf_muscle_set_arc_samples(tlbf_muscle_set *set, int arc_samples, tlbf_error *err);
/* 1 if the engine solved muscle i's path in the last evaluation. */
int tlbf_muscle_path_solved(const tlbf_muscle_set *set, int i);

/* ------------------------------------------------------------ forces */

typedef enum tlbf_tendon_model {
    TLBF_TENDON_RIGID = 0,  /* the fibre follows the path (the default) */
    TLBF_TENDON_EQUILIBRIUM /* elastic tendon in fibre-tendon equilibrium */
} tlbf_tendon_model;

/* Muscle forces at the state for activations a (r, each in [0, 1]): per
 * muscle the full tlbf_muscle_eval (force, active_gain = F_ii of
 * docs/math.md sec. 6, passive_force, isometric_force at a = 1, fibre
 * length, tendon strain, equilibrium residual) at lmt = l(q), vmt = ldot,
 * and tau = -L^T f (n), the generalized force the muscles exert
 * (B^T a + passive). eval or tau may be NULL. */
int tlbf_muscle_forces(tlbf_muscle_set *set, tlbf_state *st, const double *activation,
                       tlbf_tendon_model tendon, struct tlbf_muscle_eval *eval, double *tau,
                       tlbf_error *err);

/* -------------------------------------------------------- continuity */

/* The continuity rule of a sweep (docs/paths.md): the change of a moment arm
 * from sample k-1 to k, d_k, is a jump when |d_k| > abs_tol + ratio * (mean
 * of |d_{k-1}| and |d_{k+1}|, those that exist). A jump where the muscle's
 * contact mask changed between k-1 and k is a genuine touch-down or
 * lift-off; one where it did not is a defect to report. */
typedef struct tlbf_continuity_options {
    double abs_tol; /* m; <= 0: 1e-4 */
    double ratio;   /* <= 0: 10 */
} tlbf_continuity_options;

typedef struct tlbf_moment_arm_jump {
    int step;   /* sample k (the jump is between k-1 and k) */
    int muscle; /* 0..r-1 */
    int column; /* 0..p-1 (coordinate of the moment arm) */
    double before, after;
    int contact_changed; /* 1: a wrap touched or left there */
} tlbf_moment_arm_jump;

/* Samples k = 0..n_steps-1 of moment arms arms[k*r*p + i + r*j] (each one
 * column-major r x p block as tlbf_muscle_moment_arms gives) and contact
 * masks contacts[k*r + i] (tlbf_muscle_path_contact_mask; NULL: unknown,
 * every jump counts as a defect).
 * Writes up to max_jumps jumps in sample order and returns how many there
 * are in all (>= 0), or a negative TLBF_E* code. */
int tlbf_moment_arm_jumps(int n_steps, int r, int p, const double *arms,
                          const unsigned long long *contacts, const tlbf_continuity_options *opt,
                          tlbf_moment_arm_jump *jumps, int max_jumps, tlbf_error *err);

#ifdef __cplusplus
}
#endif
#endif
