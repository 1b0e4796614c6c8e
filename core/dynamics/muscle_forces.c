/* muscle_forces.c - musculotendon forces at a state and the generalized
 * force they exert, tau = -L^T f (docs/math.md sec. 6), and the continuity
 * rule of a moment-arm sweep (docs/paths.md, "Moment arms, the constraint
 * manifold and continuity"). */
#include <math.h>
#include <string.h>

#include "system_internal.h"

int tlbf_muscle_forces(tlbf_muscle_set *set, tlbf_state *st, const double *activation,
                       tlbf_tendon_model tendon, tlbf_muscle_eval *eval, double *tau,
                       tlbf_error *err)
{
    if (!set || !st || !activation)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_muscle_forces: NULL argument");
    if (tendon != TLBF_TENDON_RIGID && tendon != TLBF_TENDON_EQUILIBRIUM)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_muscle_forces: unknown tendon model %d",
                              (int)tendon);
    int r = set->r, n = set->n;
    for (int i = 0; i < r; ++i)
        if (!(activation[i] >= 0.0 && activation[i] <= 1.0))
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "tlbf_muscle_forces: activation of muscle '%s' is %g, not in "
                                  "[0, 1]",
                                  tlbf_muscle_name(set->muscles[i]), activation[i]);
    int rc = tlbf_msys_eval_paths(set, st, 1, err);
    if (rc) return rc;
    tlbf_state_get_u(set->sys, st, set->u);
    if (tau) memset(tau, 0, (size_t)n * sizeof *tau);
    for (int i = 0; i < r; ++i) {
        double vmt = 0.0;
        for (int j = 0; j < n; ++j)
            vmt += set->L[i + (size_t)r * j] * set->u[j];
        tlbf_muscle_eval e;
        rc = tendon == TLBF_TENDON_RIGID
            ? tlbf_muscle_eval_rigid(set->muscles[i], set->length[i], vmt, activation[i], &e, err)
            : tlbf_muscle_eval_equilibrium(set->muscles[i], set->length[i], vmt, activation[i], &e,
                                           err);
        if (rc) return rc;
        if (eval) eval[i] = e;
        for (int j = 0; tau && j < n; ++j)
            tau[j] -= set->L[i + (size_t)r * j] * e.force;
    }
    return 0;
}

/* Mean absolute change of the neighbouring intervals of interval k (k-1..k),
 * those inside the sweep; -1 when there is none. */
static double neighbour_change(int n_steps, int rp, const double *arms, int k, size_t idx)
{
    double s = 0.0;
    int c = 0;
    if (k >= 2) {
        s += fabs(arms[(size_t)(k - 1) * rp + idx] - arms[(size_t)(k - 2) * rp + idx]);
        ++c;
    }
    if (k + 1 < n_steps) {
        s += fabs(arms[(size_t)(k + 1) * rp + idx] - arms[(size_t)k * rp + idx]);
        ++c;
    }
    return c ? s / c : -1.0;
}

int tlbf_moment_arm_jumps(int n_steps, int r, int p, const double *arms,
                          const unsigned long long *contacts, const tlbf_continuity_options *opt,
                          tlbf_moment_arm_jump *jumps, int max_jumps, tlbf_error *err)
{
    if (n_steps < 0 || r < 0 || p < 0 || (n_steps && r && p && !arms) || (max_jumps > 0 && !jumps))
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_moment_arm_jumps: bad arguments");
    double abs_tol = opt && opt->abs_tol > 0 ? opt->abs_tol : 1e-4;
    double ratio = opt && opt->ratio > 0 ? opt->ratio : 10.0;
    int rp = r * p, count = 0;
    for (int k = 1; k < n_steps; ++k)
        for (int j = 0; j < p; ++j)
            for (int i = 0; i < r; ++i) {
                size_t idx = (size_t)i + (size_t)r * j;
                double before = arms[(size_t)(k - 1) * rp + idx],
                       after = arms[(size_t)k * rp + idx];
                double change = fabs(after - before);
                if (!isfinite(change))
                    return tlbf_error_set(err, TLBF_ENUMERIC,
                                          "tlbf_moment_arm_jumps: moment arm of muscle %d, "
                                          "column %d is not finite at sample %d",
                                          i, j, k);
                double nb = neighbour_change(n_steps, rp, arms, k, idx);
                if (change <= abs_tol + ratio * (nb > 0 ? nb : 0.0)) continue;
                if (count < max_jumps)
                    jumps[count] = (tlbf_moment_arm_jump){
                        .step = k,
                        .muscle = i,
                        .column = j,
                        .before = before,
                        .after = after,
                        .contact_changed = contacts &&
                            contacts[(size_t)k * r + i] != contacts[(size_t)(k - 1) * r + i]};
                ++count;
            }
    return count;
}
