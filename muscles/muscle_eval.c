/* muscle_eval.c - evaluating a musculotendon actuator: rigid tendon,
 * elastic tendon in fibre-tendon equilibrium, and elastic tendon with the
 * fibre length as a state (docs/muscles.md).
 *
 * Geometry: the fixed-width pennation model (OpenSim's
 * MuscleFixedWidthPennationModel): l_M sin(alpha) = h = l_opt sin(alpha_0),
 * so the fibre's length along the tendon is x = sqrt(l_M^2 - h^2), cos(alpha)
 * = x / l_M and l_MT = x + l_T. Fibre force F_M = F0 (a f_L f_V + f_PE +
 * beta v), along the tendon F_M cos(alpha).
 *
 * The scalar equations are solved by a bracketed (safeguarded) Newton
 * iteration written here, not GSL's root solvers: gsl_root_fsolver_alloc
 * allocates, the evaluations must not, and a solver stored in the muscle
 * would be shared mutable state between threads that evaluate one muscle. */
#include "muscle_internal.h"

#include <math.h>
#include <string.h>

double muscle_solve_increasing(muscle_scalar_fn f, const void *ctx, const double bracket[2],
                               const double limits[2], double ftol, double xtol, double *residual)
{
    double d, lo = bracket[0], hi = bracket[1];
    double flo = f(lo, &d, ctx), fhi = f(hi, &d, ctx);
    /* widen until the sign changes (the function is increasing), never
     * past the limits */
    for (int i = 0; i < 60 && flo > 0.0 && lo > limits[0]; i++) {
        double w = hi - lo;
        hi = lo;
        fhi = flo;
        lo = fmax(lo - 2.0 * w, limits[0]);
        flo = f(lo, &d, ctx);
    }
    for (int i = 0; i < 60 && fhi < 0.0 && hi < limits[1]; i++) {
        double w = hi - lo;
        lo = hi;
        flo = fhi;
        hi = fmin(hi + 2.0 * w, limits[1]);
        fhi = f(hi, &d, ctx);
    }
    if (flo >= 0.0) { /* no sign change: the end nearest to one */
        *residual = flo;
        return lo;
    }
    if (fhi <= 0.0) {
        *residual = fhi;
        return hi;
    }
    double x = 0.5 * (lo + hi);
    double fx = f(x, &d, ctx);
    for (int it = 0; it < 200; it++) {
        if (fabs(fx) <= ftol) break;
        if (fx < 0.0)
            lo = x;
        else
            hi = x;
        if (hi - lo <= xtol * (1.0 + fabs(x))) break;
        double next = (d > 0.0) ? x - fx / d : lo - 1.0;
        if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
        x = next;
        fx = f(x, &d, ctx);
    }
    *residual = fx;
    return x;
}

/* Everything at one fibre length along the tendon x and activation a. */
typedef struct fibre_state {
    double lce, cos_a, lN, vN, fl, dfl, fpe, dfpe, fv, dfv_dv, dfv_da;
    double fm_at;    /* fibre force along the tendon (N) */
    double dfm_at;   /* its derivative in x at fixed lmt, vmt (N/m) */
    double dfm_at_a; /* its derivative in a (N) */
} fibre_state;

/* The fibre at along-tendon length x; fibre velocity from the lengthening
 * rate vmt with the tendon not stretching at this instant (v_T = 0:
 * d l_M / dt = vmt cos(alpha)); fv_activation is the a of Thelen's scaling. */
static void fibre_at(const tlbf_muscle *m, double x, double vmt, double a, double fv_activation,
                     fibre_state *s)
{
    const double F0 = m->max_isometric_force, lopt = m->optimal_fiber_length, h = m->width;
    s->lce = sqrt(x * x + h * h);
    s->cos_a = x / s->lce;
    double dcos_dx = h * h / (s->lce * s->lce * s->lce);
    s->lN = s->lce / lopt;
    s->vN = vmt * s->cos_a / m->velocity_scale;
    double dvN_dx = vmt * dcos_dx / m->velocity_scale;
    s->fl = muscle_active_fl(m, s->lN, &s->dfl);
    s->fpe = muscle_passive_fl(m, s->lN, &s->dfpe);
    s->fv = muscle_force_velocity(m, s->vN, fv_activation, &s->dfv_dv, &s->dfv_da);
    double fm = F0 * (a * s->fl * s->fv + s->fpe + m->damping * s->vN);
    double dfm = F0 *
        ((a * s->dfl * s->fv + s->dfpe) * s->cos_a / lopt +
         (a * s->fl * s->dfv_dv + m->damping) * dvN_dx);
    s->fm_at = fm * s->cos_a;
    s->dfm_at = dfm * s->cos_a + fm * dcos_dx;
    s->dfm_at_a = F0 * s->fl * (s->fv + a * s->dfv_da) * s->cos_a;
}

static int no_fibre(const tlbf_muscle *m, double x, tlbf_error *err)
{
    return tlbf_error_set(err, TLBF_ENUMERIC,
                          "%s: musculotendon length leaves the fibre %g m along the tendon "
                          "(tendon slack length %g m): a fibre needs a positive length",
                          m->where, x, m->tendon_slack_length);
}

static int check_args(const tlbf_muscle *m, double lmt, double vmt, double a, tlbf_error *err)
{
    if (!isfinite(lmt) || !isfinite(vmt) || !isfinite(a))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: length %g m, lengthening rate %g m/s and activation %g "
                              "must be finite",
                              m->where, lmt, vmt, a);
    return TLBF_OK;
}

static void path_actuator(const tlbf_muscle *m, double lmt, double vmt, double a,
                          tlbf_muscle_eval *out)
{
    memset(out, 0, sizeof *out);
    out->active_gain = m->max_isometric_force;
    out->force = a * m->max_isometric_force;
    out->isometric_force = m->max_isometric_force;
    out->fiber_length = lmt;
    out->fiber_velocity = vmt;
}

int tlbf_muscle_eval_rigid(const tlbf_muscle *m, double lmt, double vmt, double a,
                           tlbf_muscle_eval *out, tlbf_error *err)
{
    int rc = check_args(m, lmt, vmt, a, err);
    if (rc) return rc;
    if (m->kind == MUSCLE_PATH_ACTUATOR) {
        path_actuator(m, lmt, vmt, a, out);
        return TLBF_OK;
    }
    double x = lmt - m->tendon_slack_length;
    if (!(x > 0.0)) return no_fibre(m, x, err);
    /* linear in a (docs/math.md sec. 6): Thelen's velocity scaling taken at a = 1 */
    fibre_state s;
    fibre_at(m, x, vmt, 0.0, 1.0, &s);
    const double F0 = m->max_isometric_force;
    memset(out, 0, sizeof *out);
    out->active_gain = F0 * s.fl * s.fv * s.cos_a;
    out->passive_force = s.fm_at;
    out->force = out->active_gain * a + out->passive_force;
    out->isometric_force = F0 * s.fl * s.cos_a;
    out->fiber_length = s.lce;
    out->fiber_velocity = vmt * s.cos_a;
    out->pennation = acos(s.cos_a);
    out->tendon_length = m->tendon_slack_length;
    return TLBF_OK;
}

typedef struct equilibrium_ctx {
    const tlbf_muscle *m;
    double lmt, vmt, a;
} equilibrium_ctx;

/* r(x) = F_M cos(alpha) - F_T: increasing in x wherever the tendon is taut. */
static double equilibrium_residual(double x, double *d, const void *ctx)
{
    const equilibrium_ctx *c = ctx;
    const tlbf_muscle *m = c->m;
    fibre_state s;
    fibre_at(m, x, c->vmt, c->a, c->a, &s);
    double lts = m->tendon_slack_length, dft;
    double ft = muscle_tendon_fl(m, (c->lmt - x - lts) / lts, &dft);
    *d = s.dfm_at + m->max_isometric_force * dft / lts;
    return s.fm_at - m->max_isometric_force * ft;
}

typedef struct equilibrium {
    double x, residual, force, gain;
    fibre_state s;
    double strain;
} equilibrium;

static void solve_equilibrium(const tlbf_muscle *m, double lmt, double vmt, double a,
                              equilibrium *e)
{
    equilibrium_ctx c = {m, lmt, vmt, a};
    const double lopt = m->optimal_fiber_length, lts = m->tendon_slack_length;
    /* x between a vanishing fibre and a vanishing tendon, starting from the
     * interval where the tendon is taut */
    const double limits[2] = {1e-6 * lopt, fmax(lmt - 1e-6 * lts, 2e-6 * lopt)};
    const double bracket[2] = {limits[0], fmin(fmax(lmt - lts, 2e-6 * lopt), limits[1])};
    e->x = muscle_solve_increasing(equilibrium_residual, &c, bracket, limits,
                                   1e-13 * m->max_isometric_force, 1e-15, &e->residual);
    fibre_at(m, e->x, vmt, a, a, &e->s);
    double dft;
    e->strain = (lmt - e->x - lts) / lts;
    e->force = m->max_isometric_force * muscle_tendon_fl(m, e->strain, &dft);
    /* d F_T / d a along the solution: k_T r_a / r_x, k_T = F0 f_T' / l_TS */
    double kt = m->max_isometric_force * dft / lts, rx = e->s.dfm_at + kt;
    e->gain = rx > 0.0 ? kt * e->s.dfm_at_a / rx : 0.0;
}

static int check_elastic(const tlbf_muscle *m, tlbf_error *err)
{
    if (m->tendon_slack_length > 0.0) return TLBF_OK;
    return tlbf_error_set(err, TLBF_EINVAL,
                          "%s: an elastic tendon needs a positive tendon_slack_length, not %g",
                          m->where, m->tendon_slack_length);
}

int tlbf_muscle_eval_equilibrium(const tlbf_muscle *m, double lmt, double vmt, double a,
                                 tlbf_muscle_eval *out, tlbf_error *err)
{
    int rc = check_args(m, lmt, vmt, a, err);
    if (rc) return rc;
    if (m->kind == MUSCLE_PATH_ACTUATOR) {
        path_actuator(m, lmt, vmt, a, out);
        return TLBF_OK;
    }
    if ((rc = check_elastic(m, err))) return rc;
    /* the state asked for, a = 0 (passive) and the isometric pair; the
     * same problem is not solved twice */
    equilibrium e, passive, iso, iso0;
    solve_equilibrium(m, lmt, vmt, a, &e);
    if (a == 0.0)
        passive = e;
    else
        solve_equilibrium(m, lmt, vmt, 0.0, &passive);
    if (a == 1.0 && vmt == 0.0)
        iso = e;
    else
        solve_equilibrium(m, lmt, 0.0, 1.0, &iso);
    if (vmt == 0.0)
        iso0 = passive;
    else
        solve_equilibrium(m, lmt, 0.0, 0.0, &iso0);
    memset(out, 0, sizeof *out);
    out->force = e.force;
    out->active_gain = e.gain;
    out->passive_force = passive.force;
    out->isometric_force = iso.force - iso0.force; /* the active part, as the rigid one */
    out->fiber_length = e.s.lce;
    out->fiber_velocity = vmt * e.s.cos_a;
    out->pennation = acos(e.s.cos_a);
    out->tendon_length = lmt - e.x;
    out->tendon_strain = e.strain;
    out->residual = e.residual;
    return TLBF_OK;
}

int tlbf_muscle_eval_state(const tlbf_muscle *m, double lmt, double vmt, double a,
                           double fiber_length, tlbf_muscle_eval *out, tlbf_error *err)
{
    int rc = check_args(m, lmt, vmt, a, err);
    if (rc) return rc;
    if (m->kind == MUSCLE_PATH_ACTUATOR) {
        path_actuator(m, lmt, vmt, a, out);
        return TLBF_OK;
    }
    if ((rc = check_elastic(m, err))) return rc;
    const double F0 = m->max_isometric_force, h = m->width, lts = m->tendon_slack_length;
    if (!isfinite(fiber_length) || !(fiber_length > h))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: fibre length %g m must exceed the muscle's width %g m", m->where,
                              fiber_length, h);
    double x = sqrt(fiber_length * fiber_length - h * h);
    double cos_a = x / fiber_length, lN = fiber_length / m->optimal_fiber_length, d;
    double strain = (lmt - x - lts) / lts;
    double ft = muscle_tendon_fl(m, strain, &d);
    double fl = muscle_active_fl(m, lN, &d), fpe = muscle_passive_fl(m, lN, &d);
    /* OpenSim's activation floor keeps Thelen's inverse curve finite */
    double av = (m->kind == MUSCLE_THELEN) ? fmax(a, m->min_activation) : a;
    double vN = muscle_fiber_velocity(m, av, fl, ft / cos_a - fpe);
    memset(out, 0, sizeof *out);
    out->force = F0 * ft;
    out->passive_force = out->force; /* at a fixed fibre length F_T does not depend on a */
    equilibrium iso, iso0;
    solve_equilibrium(m, lmt, 0.0, 1.0, &iso);
    solve_equilibrium(m, lmt, 0.0, 0.0, &iso0);
    out->isometric_force = iso.force - iso0.force;
    out->fiber_length = fiber_length;
    out->fiber_velocity = vN * m->velocity_scale;
    out->pennation = acos(cos_a);
    out->tendon_length = lmt - x;
    out->tendon_strain = strain;
    /* the state's own balance, F_M cos(alpha) - F_T at the returned velocity */
    double dv, da, fv = muscle_force_velocity(m, vN, av, &dv, &da);
    out->residual = F0 * (av * fl * fv + fpe + m->damping * vN) * cos_a - out->force;
    return TLBF_OK;
}
