/* bridge_integrator.cpp - time stepping: Simbody's Runge-Kutta-Merson with
 * constraint projection, and the force callback's context. */
#include "bridge_internal.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

using namespace tlbf_bridge;

/* ========================================================= integration */

/* The context lives here, at a fixed address for the integrator's life; the
 * integrator's own State points to it (BridgeForces::attachIntegrator). */
struct tlbf_sb_integrator {
    const tlbf_sb_model *m = nullptr;
    tlbf_sb_state *s = nullptr;
    std::unique_ptr<RungeKuttaMersonIntegrator> integ;
    IntegContext ctx;
    bool failed = false;
};

namespace
{
/* The integrator's state, handed to the user: without the integrator's
 * context, so realizing it elsewhere never calls the force callback. */
void hand_back(tlbf_sb_integrator *it)
{
    it->s->own = it->integ->getState();
    it->m->fg->attachIntegrator(it->s->own, nullptr);
    it->s->applied_set = false;
}

/* Why Simbody could not integrate, in the model's terms, found by looking at
 * the state it stopped at: a coordinate without inertia (a massless body on
 * a moving joint makes M singular and the step size collapse) or a
 * non-finite coordinate. Empty when neither explains it. */
std::string diagnose_failure(const tlbf_sb_integrator *it)
{
    try {
        const QuietConsole quiet; /* called from a catch, outside the step's guard */
        const tlbf_sb_model *m = it->m;
        State s = it->integ->getState();
        m->fg->attachIntegrator(s, nullptr);
        for (int i = 0; i < m->nq; ++i)
            if (!std::isfinite(s.getQ()[m->qmap[(size_t)i]]) || !std::isfinite(s.getU()[i]))
                return format("%s is not finite at t = %.9g", coordinate_label(m, i).c_str(),
                              s.getTime());
        m->sys.realize(s, Stage::Position);
        Matrix M;
        m->matter.calcM(s, M);
        double largest = 0;
        for (int i = 0; i < m->nu; ++i)
            largest = std::max(largest, std::fabs(M(i, i)));
        for (int i = 0; i < m->nu; ++i)
            if (!(M(i, i) > 1e-12 * largest))
                return format("%s moves nothing with inertia at t = %.9g (singular mass matrix: "
                              "a massless body on a moving joint?)",
                              coordinate_label(m, i).c_str(), s.getTime());
    } catch (...) { /* no diagnosis then; the caller still reports Simbody's text */
    }
    return std::string();
}

/* Give st n_z auxiliary states (a Model-stage change reallocates every
 * continuous variable: q, u and t are kept, z starts at z0). */
void set_aux_count(const tlbf_sb_model *m, State &st, int nz, const double *z0)
{
    if (m->fg->auxCount(st) != nz) {
        const Real t = st.getTime();
        const Vector q = st.getQ(), u = st.getU();
        m->fg->setAuxCount(st, nz);
        m->sys.realizeModel(st);
        st.updTime() = t;
        st.updQ() = q;
        st.updU() = u;
    }
    Vector &z = m->fg->updZ(st);
    for (int i = 0; i < nz; ++i)
        z[i] = z0[i];
}

/* Both entry points: exactly one of force (or neither) and aux is used. */
int create_integrator(const tlbf_sb_model *m, tlbf_sb_state *s,
                      const tlbf_sb_integrator_options *opt, tlbf_sb_force_fn force,
                      tlbf_sb_aux_fn aux, int nz, const double *z0, void *user,
                      tlbf_sb_integrator **it, tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    if (!it) return fail(err, TLBF_EINVAL, "tlbf_sb_integrator_create: NULL output");
    *it = nullptr;
    int rc = check_writable(m, s, "tlbf_sb_integrator_create", err);
    if (rc) return rc;
    const double acc = opt && opt->accuracy > 0 ? opt->accuracy : 1e-6;
    const double ctol = opt && opt->constraint_tolerance > 0 ? opt->constraint_tolerance : acc;
    const double hmax = opt ? opt->max_step : 0;
    if (!std::isfinite(acc) || !std::isfinite(ctol) || !std::isfinite(hmax) || hmax < 0 || acc >= 1)
        return fail(err, TLBF_EINVAL,
                    "tlbf_sb_integrator_create: bad options (accuracy %g, constraint tolerance "
                    "%g, max step %g)",
                    acc, ctol, hmax);
    std::unique_ptr<tlbf_sb_integrator> ni(new tlbf_sb_integrator());
    ni->m = m;
    ni->s = s;
    ni->ctx.fn = force;
    ni->ctx.aux = aux;
    ni->ctx.z.assign((size_t)nz, 0.0);
    ni->ctx.zdot.assign((size_t)nz, 0.0);
    ni->ctx.user = user;
    ni->ctx.model = m;
    ni->ctx.view.view = true;
    ni->ctx.view.cur = nullptr;
    init_state(m, &ni->ctx.view);
    ni->ctx.view.cur = nullptr;
    ni->ctx.tau.assign((size_t)m->nu, 0.0);
    ni->integ.reset(new RungeKuttaMersonIntegrator(m->sys));
    ni->integ->setAccuracy(acc);
    ni->integ->setConstraintTolerance(ctol);
    if (hmax > 0) ni->integ->setMaximumStepSize(hmax);
    ni->integ->setAllowInterpolation(false);
    ni->integ->setReturnEveryInternalStep(false);
    /* Satisfy the couplings by moving only the dependent coordinates
     * before Simbody's initial projection, which would move the
     * independent ones too (where the dependents are ball/free angles,
     * Simbody's projection does it). */
    if (m->nc) {
        tlbf_error perr{};
        const int prc = tlbf_sb_project_couplings(m, s, &perr);
        if (prc && prc != TLBF_EUNSUPPORTED)
            return fail(err, prc, "tlbf_sb_integrator_create: %s", perr.message);
    }
    State start = s->own;
    /* forces set by tlbf_sb_forward_dynamics must not leak into the motion */
    m->fg->setApplied(start, nullptr, m->nu);
    set_aux_count(m, start, nz, z0);
    m->fg->attachIntegrator(start, &ni->ctx);
    try {
        ni->integ->initialize(start);
    } catch (...) {
        /* Simbody may wrap the callback's stop in its own exception */
        if (!ni->ctx.rc) throw;
    }
    if (ni->ctx.rc)
        return fail(err, ni->ctx.rc, "tlbf_sb_integrator_create: force callback returned %d",
                    ni->ctx.rc);
    hand_back(ni.get());
    *it = ni.release();
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_integrator_create",
                  format("starting an integration at t = %.9g", tlbf_sb_get_time(m, s)))
}

} // namespace

extern "C" int tlbf_sb_integrator_create(const tlbf_sb_model *m, tlbf_sb_state *s,
                                         const tlbf_sb_integrator_options *opt,
                                         tlbf_sb_force_fn force, void *user,
                                         tlbf_sb_integrator **it, tlbf_error *err)
{
    return create_integrator(m, s, opt, force, nullptr, 0, nullptr, user, it, err);
}

extern "C" int tlbf_sb_integrator_create_aux(const tlbf_sb_model *m, tlbf_sb_state *s,
                                             const tlbf_sb_integrator_options *opt, int n_z,
                                             const double *z0, tlbf_sb_aux_fn fn, void *user,
                                             tlbf_sb_integrator **it, tlbf_error *err)
{
    if (it) *it = nullptr;
    if (n_z < 1 || !z0 || !fn)
        return fail(err, TLBF_EINVAL,
                    "tlbf_sb_integrator_create_aux: needs n_z >= 1 (got %d), initial values and "
                    "a callback",
                    n_z);
    int rc = check_input(z0, n_z, "z0", "tlbf_sb_integrator_create_aux", err);
    if (rc) return rc;
    return create_integrator(m, s, opt, nullptr, fn, n_z, z0, user, it, err);
}

extern "C" int tlbf_sb_integrator_get_z(const tlbf_sb_integrator *it, double *z, tlbf_error *err)
{
    if (!it || (!z && !it->ctx.z.empty()))
        return fail(err, TLBF_EINVAL, "tlbf_sb_integrator_get_z: NULL argument");
    TLBF_SB_TRY
    const Vector &zs = it->m->fg->getZ(it->integ->getState());
    for (int i = 0; i < (int)it->ctx.z.size(); ++i)
        z[i] = zs[i];
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_integrator_get_z", "reading the auxiliary states")
}

extern "C" int tlbf_sb_integrator_step_to(tlbf_sb_integrator *it, double t, tlbf_error *err)
{
    if (!it) return fail(err, TLBF_EINVAL, "tlbf_sb_integrator_step_to: NULL integrator");
    if (it->failed)
        return fail(err, TLBF_EINVAL,
                    "tlbf_sb_integrator_step_to: the integrator failed earlier; create a new one");
    if (!std::isfinite(t)) return fail(err, TLBF_EINVAL, "tlbf_sb_integrator_step_to: t is %g", t);
    double t_start = NAN;
    try {
        const QuietConsole quiet;
        Integrator &I = *it->integ;
        t_start = I.getTime();
        if (t < I.getTime())
            return fail(err, TLBF_EINVAL,
                        "tlbf_sb_integrator_step_to: t = %g is before the current time %g", t,
                        I.getTime());
        while (I.getTime() < t) {
            I.stepTo(t);
            if (it->ctx.rc) throw CallbackStop{it->ctx.rc};
            if (I.isSimulationOver()) {
                it->failed = true;
                return fail(
                    err, TLBF_EDIVERGED,
                    "tlbf_sb_integrator_step_to: Simbody ended the simulation at t = %g "
                    "(%s)",
                    I.getTime(),
                    Integrator::getTerminationReasonString(I.getTerminationReason()).c_str());
            }
        }
        hand_back(it);
        return TLBF_OK;
    } catch (const CallbackStop &stop) {
        it->failed = true;
        return fail(err, stop.code,
                    "tlbf_sb_integrator_step_to: force callback returned %d (%s) at t = %.9g; "
                    "integration stopped",
                    stop.code, tlbf_strerror(stop.code), it->ctx.t_fail);
    } catch (const std::exception &e) {
        it->failed = true;
        if (it->ctx.rc)
            return fail(err, it->ctx.rc,
                        "tlbf_sb_integrator_step_to: force callback returned %d (%s) at "
                        "t = %.9g; integration stopped",
                        it->ctx.rc, tlbf_strerror(it->ctx.rc), it->ctx.t_fail);
        return fail_exception(err, "tlbf_sb_integrator_step_to",
                              format("integrating from t = %.9g to t = %.9g", t_start, t), e,
                              diagnose_failure(it));
    } catch (...) {
        it->failed = true;
        return fail(err, TLBF_ESIMBODY, "tlbf_sb_integrator_step_to: unknown C++ exception");
    }
}

extern "C" void tlbf_sb_integrator_stats(const tlbf_sb_integrator *it, long *steps,
                                         long *evaluations)
{
    if (!it) return;
    try {
        if (steps) *steps = it->integ->getNumStepsTaken();
        if (evaluations) *evaluations = it->integ->getNumRealizations();
    } catch (...) {
    }
}

extern "C" void tlbf_sb_integrator_free(tlbf_sb_integrator *it)
{
    try {
        delete it;
    } catch (...) {
    }
}
