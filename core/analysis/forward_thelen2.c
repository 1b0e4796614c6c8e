/* forward_thelen2.c - OpenSim 2's Thelen2003Muscle (Thelen 2003 as
 * OpenSim 2.x's Thelen2003Muscle.cpp computes it), hand-written because the
 * published arm26 forward results were made with it and muscles/ models
 * OpenSim 4's version. The differences from OpenSim 4 (docs/forward.md):
 * constant activation time constants without a floor, a passive curve
 * exp(k (l - 1) / e0) / exp(k) that is never zero (linear beyond 1 + e0), a
 * tendon with a 0.609 e0 toe, a 0.001 (1 + strain) residual stiffness,
 * fibre damping in the inverted force-velocity curve and a maximum
 * contraction velocity scaled between Vmax0 and Vmax by activation. */
#include "forward_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static double param_of(const tlbf_muscle_desc *m, const char *name, double def)
{
    for (int k = 0; k < m->n_params; ++k)
        if (strcmp(m->params[k].name, name) == 0) return m->params[k].value;
    return def;
}

int fwd_thelen2_init(const tlbf_muscle_desc *m, const char *source, fwd_thelen2 *p, tlbf_error *err)
{
    if (strcmp(m->class_name, "Thelen2003Muscle") != 0)
        return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                              "%s: muscle '%s' is a %s: OpenSim 2's muscle dynamics exist for "
                              "Thelen2003Muscle only (use --muscle-dynamics model)",
                              source, m->name, m->class_name);
    memset(p, 0, sizeof *p);
    p->F0 = m->max_isometric_force;
    p->lopt = m->optimal_fiber_length;
    p->lts = m->tendon_slack_length;
    p->width = p->lopt * sin(m->pennation_angle);
    p->tau_act = param_of(m, "activation_time_constant", 0.01);
    p->tau_deact = param_of(m, "deactivation_time_constant", 0.04);
    p->vmax = m->max_contraction_velocity > 0 ? m->max_contraction_velocity : 10.0;
    p->vmax0 = param_of(m, "Vmax0", 5.0);
    p->tendon_strain0 = param_of(m, "FmaxTendonStrain", 0.033);
    p->muscle_strain0 = param_of(m, "FmaxMuscleStrain", 0.6);
    p->kshape_active = param_of(m, "KshapeActive", 0.5);
    p->kshape_passive = param_of(m, "KshapePassive", 4.0);
    p->damping = param_of(m, "damping", 0.05);
    p->af = param_of(m, "Af", 0.3);
    p->flen = param_of(m, "Flen", 1.8);
    if (!(p->F0 > 0 && p->lopt > 0 && p->lts > 0 && p->tau_act > 0 && p->tau_deact > 0 &&
          p->tendon_strain0 > 0 && p->muscle_strain0 > 0 && p->kshape_active > 0 && p->af > 0 &&
          p->flen > 1))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: muscle '%s': a parameter of OpenSim 2's Thelen model is out of "
                              "range (forces, lengths, time constants, strains, Af must be "
                              "positive, Flen above 1)",
                              source, m->name);
    return 0;
}

int fwd_thelen2_init_set(const tlbf_muscle_set *set, const char *what, fwd_thelen2 **out,
                         tlbf_error *err)
{
    const int r = tlbf_muscle_set_count(set);
    const tlbf_model_desc *d = tlbf_system_desc(tlbf_muscle_set_system(set));
    const char *src = d->source && d->source[0] ? d->source : d->name;
    fwd_thelen2 *p = calloc((size_t)r + 1, sizeof *p);
    if (!p) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory for %d muscles", r);
    for (int i = 0; i < r; ++i) {
        const tlbf_muscle_desc *m = tlbf_muscle_set_desc(set, i);
        int rc = strcmp(m->class_name, "Thelen2003Muscle") != 0
            ? tlbf_error_set(err, TLBF_EUNSUPPORTED,
                             "%s: muscle '%s' is a %s: OpenSim 2's %s exists for "
                             "Thelen2003Muscle only (use --physiology opensim4)",
                             src, m->name, m->class_name, what)
            : fwd_thelen2_init(m, src, &p[i], err);
        if (rc) {
            free(p);
            return rc;
        }
    }
    *out = p;
    return TLBF_OK;
}

static double tendon_force(const fwd_thelen2 *p, double strain)
{
    const double toe_strain = 0.609 * p->tendon_strain0, toe_force = 1.0 / 3.0, ktoe = 3.0;
    double f = 0.0;
    if (strain > toe_strain)
        f = 1.712 / p->tendon_strain0 * (strain - toe_strain) + toe_force;
    else if (strain > 0)
        f = toe_force * (exp(ktoe * strain / toe_strain) - 1.0) / (exp(ktoe) - 1.0);
    return f + 0.001 * (1.0 + strain);
}

static double passive_force(const fwd_thelen2 *p, double lN)
{
    const double k = p->kshape_passive, e0 = p->muscle_strain0;
    if (lN > 1.0 + e0) return 1.0 + k / e0 * (lN - (1.0 + e0)); /* the slope there */
    return exp(k * (lN - 1.0) / e0) / exp(k);
}

static double active_force(const fwd_thelen2 *p, double lN)
{
    return exp(-(lN - 1.0) * (lN - 1.0) / p->kshape_active);
}

static double cos_pennation(const fwd_thelen2 *p, double lf)
{
    double s = lf > 0 ? p->width / lf : 1.0;
    return s >= 1.0 ? 0.0 : sqrt(1.0 - s * s);
}

/* Normalized fibre velocity from the force-velocity curve, inverted with
 * damping and linear extensions (calcFiberVelocity). */
static double fibre_velocity(const fwd_thelen2 *p, double a, double fl, double fv)
{
    const double eps = 1e-6, af = p->af, flen = p->flen, d = p->damping;
    if (a < eps) a = eps;
    const double Fa = a * fl;
    if (fv < Fa) {
        if (fv >= 0) return (fv - Fa) / (Fa + fv / af + d);
        double v0 = -Fa / (Fa + d), v1 = (eps - Fa) / (Fa + eps / af + d);
        return v0 + fv * (v1 - v0) / eps;
    }
    const double c = (2.0 + 2.0 / af) / (flen - 1.0);
    if (fv < 0.95 * Fa * flen) return (fv - Fa) / (c * (Fa * flen - fv) + d);
    double F0 = 0.95 * Fa * flen, F1 = (0.95 + eps) * Fa * flen;
    double v0 = (F0 - Fa) / (c * (Fa * flen - F0) + d), v1 = (F1 - Fa) / (c * (Fa * flen - F1) + d);
    return v0 + (v1 - v0) / (F1 - F0) * (fv - F0);
}

void fwd_thelen2_state(const fwd_thelen2 *p, double lmt, double vmt, double a, double lf,
                       double *force, double *lf_dot)
{
    const double vmax = (a < 1.0 ? p->vmax0 + a * (p->vmax - p->vmax0) : p->vmax) * p->lopt;
    const double lN = lf / p->lopt, ca = cos_pennation(p, lf);
    const double ft = tendon_force(p, (lmt - lf * ca - p->lts) / p->lts);
    *force = ft * p->F0;
    if (fabs(ca) < 1e-12) { /* fibres across the muscle: the stiff-tendon estimate */
        double h = lmt - p->lts, nl = sqrt(h * h + p->width * p->width);
        double nca = cos_pennation(p, nl);
        *lf_dot = fabs(ft) < 1e-12 || nca <= 0 ? 0.0 : vmt / nca;
        return;
    }
    *lf_dot = vmax * fibre_velocity(p, a, active_force(p, lN), ft / ca - passive_force(p, lN));
}

double fwd_thelen2_activation_rate(const fwd_thelen2 *p, double u, double a)
{
    return (u - a) / (u >= a ? p->tau_act : p->tau_deact);
}

/* Tendon force minus the fibre's along the tendon at rest (N / F0). */
static double balance(const fwd_thelen2 *p, double lmt, double a, double lf)
{
    const double lN = lf / p->lopt, ca = cos_pennation(p, lf);
    double fa = fmax(active_force(p, lN) * a, 0.0), fp = fmax(passive_force(p, lN), 0.0);
    return tendon_force(p, (lmt - lf * ca - p->lts) / p->lts) - (fa + fp) * ca;
}

double fwd_thelen2_equilibrium(const fwd_thelen2 *p, double lmt, double a)
{
    if (lmt <= p->lts) return p->width > 0 ? p->width : 1e-6 * p->lopt;
    /* from a fibre as short as the muscle is wide (tendon over-stretched,
     * balance > 0) to one that leaves the tendon at its slack length (< 0) */
    double h = lmt - p->lts;
    double lo = fmax(p->width * (1.0 + 1e-12), 1e-9 * p->lopt);
    double hi = sqrt(h * h + p->width * p->width);
    if (balance(p, lmt, a, lo) <= 0) return lo;
    for (int k = 0; k < 200 && hi - lo > 1e-15 * hi; ++k) {
        double mid = 0.5 * (lo + hi);
        if (balance(p, lmt, a, mid) > 0)
            lo = mid;
        else
            hi = mid;
    }
    return 0.5 * (lo + hi);
}

/* OpenSim 2's Muscle::evaluateForceLengthVelocityCurve(1, 1, v): a generic
 * sigmoid in the normalized shortening speed v, not Thelen's own curve. */
static double generic_force_velocity(double v)
{
    return 1.8 - 1.8 / (1.0 + exp((0.04 - v) / 0.18));
}

double fwd_thelen2_isokinetic_force(const fwd_thelen2 *p, double lmt, double vmt, double a)
{
    double isometric = 0.0;
    if (lmt > p->lts) {
        const double lf = fwd_thelen2_equilibrium(p, lmt, a);
        isometric = p->F0 * tendon_force(p, (lmt - lf * cos_pennation(p, lf) - p->lts) / p->lts);
    }
    /* the pennation at the optimal length, as OpenSim 2 takes it here */
    const double s0 = p->width / p->lopt, cos0 = sqrt(fmax(0.0, 1.0 - s0 * s0));
    return isometric * generic_force_velocity(-cos0 * vmt / (p->vmax * p->lopt));
}

int fwd_opensim2_is_default(const tlbf_model_desc *d, char *why, size_t n)
{
    const char *ver = NULL;
    for (int k = 0; k < d->n_metadata; ++k)
        if (strcmp(d->metadata_keys[k], "opensim_document_version") == 0)
            ver = d->metadata_values[k];
    if (!ver) {
        snprintf(why, n, "not an OpenSim document");
        return 0;
    }
    const long version = strtol(ver, NULL, 10);
    if (version >= 30000) {
        snprintf(why, n, "an OpenSim %ld document (version %s)", version / 10000, ver);
        return 0;
    }
    for (int i = 0; i < d->n_muscles; ++i)
        if (strcmp(d->muscles[i].class_name, "Thelen2003Muscle") != 0) {
            snprintf(why, n,
                     "an OpenSim %s document (version %s) whose muscle '%s' is a %s, which "
                     "tlbf models as OpenSim 4 does",
                     version < 20000 ? "1" : "2", ver, d->muscles[i].name,
                     d->muscles[i].class_name);
            return 0;
        }
    snprintf(why, n, "an OpenSim %s document (version %s)", version < 20000 ? "1" : "2", ver);
    return 1;
}
