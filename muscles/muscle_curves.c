/* muscle_curves.c - the dimensionless curves of each musculotendon model:
 * active and passive force-length, tendon force-strain, force-velocity and
 * its inverse (docs/muscles.md, "The models and their curves").
 *
 * Thelen 2003 follows OpenSim's Thelen2003Muscle (calcfal, calcfpe, calcfse,
 * calcdlceN: Thelen's eqs. 6-7 with the linear extrapolation below zero
 * force and above fv_linear_extrap_threshold * Flen). Schutte 1993 follows
 * OpenSim's Schutte1993Muscle_Deprecated (its splines, calcNonzeroPassiveForce
 * and calcFiberVelocity, whose inverse is the forward curve here). Millard
 * 2012 uses the Bezier curves of muscle_bezier.c. Zajac 1989 is tlbf's
 * documented generic model. A tlbf_function given in the input replaces the
 * model's own curve. */
#include "muscle_internal.h"

#include <math.h>

static double function_value(const muscle_curve *c, double x, double *dydx)
{
    int first = 0;
    *dydx = tlbf_function_derivative(&c->function, &x, 1, &first);
    return tlbf_function_value(&c->function, &x);
}

/* Thelen's exponential passive curve: 0 up to l = 1, (e^{k(l-1)/e0}-1)/(e^k-1) above. */
static double thelen_passive(double lN, double e0, double k, double *d)
{
    if (lN <= 1.0) {
        *d = 0.0;
        return 0.0;
    }
    double den = exp(k) - 1.0, ex = exp(k * (lN - 1.0) / e0);
    *d = k / e0 * ex / den;
    return (ex - 1.0) / den;
}

/* Thelen's tendon: exponential toe up to eToe (force 0.33), then linear. */
static double thelen_tendon(const tlbf_muscle *m, double strain, double *d)
{
    const double ftoe = 0.33, ktoe = 3.0;
    if (strain > m->tendon_etoe) {
        *d = m->tendon_klin;
        return m->tendon_klin * (strain - m->tendon_etoe) + ftoe;
    }
    if (strain > 0.0) {
        double s = ftoe / (exp(ktoe) - 1.0), ex = exp(ktoe * strain / m->tendon_etoe);
        *d = s * ktoe / m->tendon_etoe * ex;
        return s * (ex - 1.0);
    }
    *d = 0.0;
    return 0.0;
}

double muscle_active_fl(const tlbf_muscle *m, double lN, double *dfl)
{
    const muscle_curve *c = &m->active_fl;
    double v;
    if (c->has_function) {
        v = function_value(c, lN, dfl);
        if (m->kind == MUSCLE_SCHUTTE && v < 0.0) { /* OpenSim clamps the spline at 0 */
            *dfl = 0.0;
            v = 0.0;
        }
        return v;
    }
    if (c->has_bezier) return muscle_bezier_value(&c->bezier, lN, dfl);
    switch (m->kind) {
    case MUSCLE_ZAJAC: {
        double s = (lN - 1.0) / m->active_width;
        if (fabs(s) >= 1.0) {
            *dfl = 0.0;
            return 0.0;
        }
        *dfl = -2.0 * s / m->active_width;
        return 1.0 - s * s;
    }
    default: { /* Thelen: exp(-(l-1)^2 / KshapeActive) */
        double x = lN - 1.0, e = exp(-x * x / m->kshape_active);
        *dfl = -2.0 * x / m->kshape_active * e;
        return e;
    }
    }
}

double muscle_passive_fl(const tlbf_muscle *m, double lN, double *dfpe)
{
    const muscle_curve *c = &m->passive_fl;
    if (c->has_function) return function_value(c, lN, dfpe);
    if (c->has_bezier) return muscle_bezier_value(&c->bezier, lN, dfpe);
    if (m->kind == MUSCLE_SCHUTTE) { /* calcNonzeroPassiveForce without a curve */
        double v = exp(8.0 * (lN - 1.0)) / exp(4.0);
        *dfpe = 8.0 * v;
        return v;
    }
    return thelen_passive(lN, m->muscle_strain_at_f0, m->kshape_passive, dfpe);
}

double muscle_tendon_fl(const tlbf_muscle *m, double strain, double *dft)
{
    const muscle_curve *c = &m->tendon_fl;
    if (c->has_bezier) return muscle_bezier_value(&c->bezier, 1.0 + strain, dft);
    if (c->has_function) {
        if (m->kind == MUSCLE_SCHUTTE && strain < 0.0) { /* calcTendonForce */
            *dft = 0.0;
            return 0.0;
        }
        return function_value(c, strain, dft);
    }
    return thelen_tendon(m, strain, dft);
}

/* Thelen's eqs. 6-7 as velocity of force, w = h(fv) in units of the
 * activation-scaled maximum velocity, with OpenSim's extrapolation. */
static double thelen_h(const tlbf_muscle *m, double fv, double *dh)
{
    const double af = m->af, flen = m->flen;
    const double c = (2.0 + 2.0 / af) / (flen - 1.0);
    const double fv_thr = m->fv_threshold * flen;
    if (fv < 0.0) { /* below zero force: the tangent at fv = 0 */
        *dh = 1.0 + 1.0 / af;
        return -1.0 + (*dh) * fv;
    }
    if (fv <= 1.0) {
        double b = 1.0 + fv / af;
        *dh = (1.0 + 1.0 / af) / (b * b);
        return (fv - 1.0) / b;
    }
    double f = fv < fv_thr ? fv : fv_thr;
    double w = (f - 1.0) / (c * (flen - f));
    *dh = (flen - 1.0) / (c * (flen - f) * (flen - f));
    if (fv > fv_thr) w += (*dh) * (fv - fv_thr);
    return w;
}

/* Inverse of thelen_h: fv as a function of w (closed form per branch). */
static double thelen_fv(const tlbf_muscle *m, double w, double *dfv_dw)
{
    const double af = m->af, flen = m->flen;
    const double c = (2.0 + 2.0 / af) / (flen - 1.0);
    double dh, w_thr = thelen_h(m, m->fv_threshold * flen, &dh);
    double fv;
    if (w < -1.0)
        fv = (w + 1.0) / (1.0 + 1.0 / af);
    else if (w <= 0.0)
        fv = (1.0 + w) / (1.0 - w / af);
    else if (w <= w_thr)
        fv = (1.0 + w * c * flen) / (1.0 + w * c);
    else
        fv = m->fv_threshold * flen + (w - w_thr) / dh;
    thelen_h(m, fv, &dh);
    *dfv_dw = 1.0 / dh;
    return fv;
}

/* Schutte's forward force-velocity (the inverse of OpenSim's
 * calcFiberVelocity, damping excluded): Hill's hyperbola when shortening,
 * the lengthening branch towards fmax = 1.4, 0 below v = -1. */
static double schutte_fv(double v, double *d)
{
    const double kv = 0.15, slope_k = 0.13, fmax = 1.4;
    if (v < -1.0) {
        *d = 0.0;
        return 0.0;
    }
    if (v <= 0.0) {
        double den = kv - v;
        *d = kv * (kv + 1.0) / (den * den);
        return kv * (1.0 + v) / den;
    }
    double s = slope_k * kv / (kv + 1.0), den = v + s;
    *d = s * (fmax - 1.0) / (den * den);
    return (fmax * v + s) / den;
}

/* Zajac 1989 (tlbf's generic form): Hill's hyperbola with a/F0 = Af when
 * shortening, a hyperbola rising to Flen with the same slope at 0 when
 * lengthening. */
static double zajac_fv(const tlbf_muscle *m, double v, double *d)
{
    const double af = m->af, flen = m->flen;
    if (v < -1.0) {
        *d = 0.0;
        return 0.0;
    }
    if (v <= 0.0) {
        double den = 1.0 - v / af;
        *d = (1.0 + 1.0 / af) / (den * den);
        return (1.0 + v) / den;
    }
    double s = 1.0 + 1.0 / af, g = 1.0 + s * v / (flen - 1.0);
    *d = s / (g * g);
    return flen - (flen - 1.0) / g;
}

double muscle_force_velocity(const tlbf_muscle *m, double vN, double a, double *dfv_dv,
                             double *dfv_da)
{
    const muscle_curve *c = &m->force_velocity;
    *dfv_da = 0.0;
    if (c->has_function) return function_value(c, vN, dfv_dv);
    if (c->has_bezier) return muscle_bezier_value(&c->bezier, vN, dfv_dv);
    switch (m->kind) {
    case MUSCLE_SCHUTTE: return schutte_fv(vN, dfv_dv);
    case MUSCLE_ZAJAC: return zajac_fv(m, vN, dfv_dv);
    default: {
        double k = m->activation_scales_velocity ? 0.25 + 0.75 * a : 1.0;
        double dw, fv = thelen_fv(m, vN / k, &dw);
        *dfv_dv = dw / k;
        if (m->activation_scales_velocity) *dfv_da = dw * (-vN / (k * k)) * 0.75;
        return fv;
    }
    }
}

typedef struct fv_target {
    const tlbf_muscle *m;
    double a, fl, target;
} fv_target;

static double fv_residual(double v, double *d, const void *ctx)
{
    const fv_target *t = ctx;
    double dv, da;
    double fv = muscle_force_velocity(t->m, v, t->a, &dv, &da);
    *d = t->a * t->fl * dv + t->m->damping;
    return t->a * t->fl * fv + t->m->damping * v - t->target;
}

double muscle_fiber_velocity(const tlbf_muscle *m, double a, double fl, double target)
{
    const muscle_curve *c = &m->force_velocity;
    if (m->kind == MUSCLE_THELEN && !c->has_function && m->damping == 0.0 && a * fl > 0.0) {
        /* OpenSim's calcdlceN: closed form in the force */
        double k = m->activation_scales_velocity ? 0.25 + 0.75 * a : 1.0, dh;
        return k * thelen_h(m, target / (a * fl), &dh);
    }
    /* Schutte's computeActuation floors the velocity-dependent force at 0 */
    if (m->kind == MUSCLE_SCHUTTE && target < 0.0) target = 0.0;
    fv_target t = {m, a, fl, target};
    const double bracket[2] = {-1.0, 1.0}, limits[2] = {-1e6, 1e6};
    double res;
    return muscle_solve_increasing(fv_residual, &t, bracket, limits, 1e-14, 1e-15, &res);
}
