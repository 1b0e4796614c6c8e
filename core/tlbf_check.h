/* tlbf_check.h - the dynamics self-check of a compiled system (`tlbf check`).
 *
 * At N random states (seeded; each independent coordinate uniform in its
 * range, dependents assembled from the couplings, speeds uniform in [-1, 1]
 * rad/s or m/s then assembled) it measures:
 *
 *  1. kkt_residual_max: for a random tau (uniform in [-1, 1] times
 *     max(1, |g|_inf)), Simbody's own forward dynamics gives udot_sb and
 *     lambda_sb; they are put into the saddle-point system of MATH.md sec. 2,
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
#ifndef TLBF_CHECK_H
#define TLBF_CHECK_H

#include "tlbf_system.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct tlbf_check_options {
    int samples;                /* random states (default 10) */
    unsigned long seed;         /* default 1 */
    double duration;            /* simulated seconds (default 1; 0 = no simulation) */
    double accuracy;            /* integrator accuracy (default 1e-8) */
    double constraint_tolerance;/* integrator projection tolerance (default 1e-10) */
    double fd_step;             /* finite-difference step (default 1e-6) */
    double tol_kkt;             /* default 1e-10 */
    double tol_jacobian;        /* default 1e-6 (central differences at 1e-6) */
    double tol_energy;          /* default 1e-5 */
    double tol_constraint;      /* default 1e-8 */
} tlbf_check_options;

typedef struct tlbf_check_result {
    int n, nc, dof;             /* coordinates, constraint rows, n - nc */
    int samples;
    double kkt_residual_max;
    double kkt_udot_max;        /* forward errors of the LAPACKE solve (informative) */
    double kkt_lambda_max;
    double jacobian_fd_error_max;
    double station_fd_error_max;   /* its two parts */
    double constraint_fd_error_max;
    int fd_columns_skipped;     /* ball/free rotation columns */
    int conservative;
    double energy_drift_rel;    /* NaN when not computed */
    double constraint_drift_max;/* NaN when not simulated */
    double energy_initial;      /* E(0), J */
    double kinetic_max;         /* J */
    double sim_duration;
    long sim_steps;
    double sim_seconds;         /* wall-clock time of the simulation */
    int pass_kkt, pass_jacobian, pass_energy, pass_constraint;
    int passed;                 /* all four */
} tlbf_check_result;

void tlbf_check_defaults(tlbf_check_options *opt);

/* Run the check (opt NULL = defaults). Returns 0 when every figure is within
 * its tolerance, TLBF_ETOLERANCE (message naming the figures) when one is
 * not, another code when a query failed. */
int tlbf_check_run(const tlbf_system *sys, const tlbf_check_options *opt, tlbf_check_result *res,
                   tlbf_error *err);

#ifdef __cplusplus
}
#endif
#endif
