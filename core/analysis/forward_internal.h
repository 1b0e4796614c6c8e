/* forward_internal.h - private to core/analysis/forward*.c: OpenSim 2's
 * Thelen2003Muscle, the muscle dynamics OpenSim's published arm26 forward
 * run was computed with (docs/forward.md). */
#ifndef TLBF_FORWARD_INTERNAL_H
#define TLBF_FORWARD_INTERNAL_H

#include "tlbf_base.h"
#include "tlbf_dynamics.h"
#include "tlbf_model.h"

/* The parameters, by OpenSim 2's names and defaults. */
typedef struct fwd_thelen2 {
    double F0, lopt, lts, width; /* width = lopt sin(pennation at optimum) */
    double tau_act, tau_deact;
    double vmax, vmax0; /* optimal lengths per second at full and at low activation */
    double tendon_strain0, muscle_strain0, kshape_active, kshape_passive;
    double damping, af, flen;
} fwd_thelen2;

/* From a Thelen2003Muscle's description; other classes are refused. */
int fwd_thelen2_init(const tlbf_muscle_desc *m, const char *source, fwd_thelen2 *p,
                     tlbf_error *err);

/* The parameters of every muscle of the set, for OpenSim 2's force per unit
 * activation: *out (count, malloc'd) on success; a muscle of another class
 * is TLBF_EUNSUPPORTED, the message naming it and `what` ("static
 * optimization physiology", "force per unit activation") and pointing to
 * --physiology opensim4. */
int fwd_thelen2_init_set(const tlbf_muscle_set *set, const char *what, fwd_thelen2 **out,
                         tlbf_error *err);

/* At musculotendon length lmt (m), lengthening rate vmt (m/s), activation a
 * and fibre length lf (m): the tendon force (N) and the fibre velocity
 * (m/s), as Thelen2003Muscle::computeActuation of OpenSim 2. */
void fwd_thelen2_state(const fwd_thelen2 *p, double lmt, double vmt, double a, double lf,
                       double *force, double *lf_dot);

/* da/dt with constant time constants (OpenSim 2, unclamped). */
double fwd_thelen2_activation_rate(const fwd_thelen2 *p, double u, double a);

/* The fibre length where tendon and fibre forces balance at rest
 * (Thelen2003Muscle::computeIsometricForce), solved by bisection to
 * rounding rather than to OpenSim's 0.01 N. */
double fwd_thelen2_equilibrium(const fwd_thelen2 *p, double lmt, double a);

/* OpenSim 2's computeIsokineticForceAssumingInfinitelyStiffTendon(s, a), the
 * force per unit activation of its static optimization: the isometric
 * tendon force at activation a (computeIsometricForce: elastic tendon in
 * equilibrium with the active and passive fibre force) times the generic
 * force-velocity factor of Muscle::evaluateForceLengthVelocityCurve at the
 * path's lengthening rate vmt taken as the fibre's (N;
 * docs/static-optimization.md). */
double fwd_thelen2_isokinetic_force(const fwd_thelen2 *p, double lmt, double vmt, double a);

/* Whether OpenSim 2's muscle semantics are the model's own: its .osim
 * document version (metadata opensim_document_version) is below 30000, as
 * OpenSim 2.x and earlier wrote them, and every muscle is a
 * Thelen2003Muscle. why (n bytes) receives the reason in words. */
int fwd_opensim2_is_default(const tlbf_model_desc *d, char *why, size_t n);

#endif
