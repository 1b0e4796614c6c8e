/* tlbf_invdyn.h - inverse dynamics over a motion, as OpenSim's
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
#ifndef TLBF_INVDYN_H
#define TLBF_INVDYN_H

#include "tlbf_base.h"
#include "tlbf_model.h"
#include "tlbf_sto.h"
#include "tlbf_system.h"

#ifdef __cplusplus
extern "C" {
#endif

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
    int n;          /* knots */
    double *x;      /* n knots */
    double *c;      /* (n-1) x 6 Taylor coefficients about each interval's midpoint */
} tlbf_quintic_spline;

/* n >= 6 strictly increasing knots (B-spline collocation through GSL's
 * gsl_bspline, banded solve through LAPACKE_dgbsv). */
int tlbf_quintic_spline_fit(tlbf_quintic_spline *s, int n, const double *x, const double *y,
                            tlbf_error *err);
/* Value (deriv 0) or derivative of order 1..5 at t; beyond the knots the end
 * pieces are extended. */
double tlbf_quintic_spline_eval(const tlbf_quintic_spline *s, double t, int deriv);
void tlbf_quintic_spline_free(tlbf_quintic_spline *s);

/* ------------------------------------------------ motion to kinematics */

typedef struct tlbf_invdyn_options {
    double lowpass_hz;  /* cut-off frequency; <= 0 or NaN: no filtering */
    const char *source; /* motion file name for messages (NULL: the table's name) */
} tlbf_invdyn_options;

/* Coordinate trajectories on the output grid, row-major [k * n_coords + i]. */
typedef struct tlbf_kinematics {
    int n_times;
    int n_coords;
    double *time;
    double *q, *qd, *qdd;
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
 * locked value is an error; columns the model does not use are reported in
 * `notes`), then fills `out` (initialized here; caller frees) with the
 * generalized forces. notes may be NULL. */
int tlbf_invdyn_run(const tlbf_system *sys, const tlbf_table *motion,
                    const tlbf_invdyn_options *opt, tlbf_table *out, tlbf_notes *notes,
                    tlbf_error *err);

#ifdef __cplusplus
}
#endif
#endif
