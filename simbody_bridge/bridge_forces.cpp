/* bridge_forces.cpp - the bridge's force subsystem: uniform gravity (at each
 * mass centre), applied generalized forces stored per State (for
 * tlbf_sb_forward_dynamics) and the generalized forces of the force callback
 * of the integrator whose State is being realized, with the rates of its
 * auxiliary states z (muscle activations, fibre lengths). Each integrator's State
 * carries a pointer to that integrator's context (a discrete variable of this
 * subsystem), so two integrators on two threads, or nested on one, each reach
 * their own callback without thread-local or global data.
 *
 * Why not GeneralForceSubsystem + Force::Gravity + Force::Custom: Simbody
 * 3.7's GeneralForceSubsystem keeps ONE mutable CalcForcesTask (holding
 * pointers to the State being realized) and one ParallelExecutor per
 * System, so two threads realizing Dynamics on one System at the same time
 * race (measured here: two integrators on two threads differed from serial
 * runs by up to 3e-7 in q, and a forward-dynamics loop by 1e2 in udot, in
 * most runs). Everything here lives in the State or is read-only. */
#include "bridge_internal.hpp"

#include <algorithm>
#include <cmath>

namespace tlbf_bridge
{

namespace
{

/* The user's forces for the state the integrator is realizing, added to the
 * mobility forces; a failing or non-finite callback stops the integration. */
void add_callback_forces(IntegContext *c, const State &s, const Vector &z, Vector &zdot,
                         Vector &mobilityForces)
{
    const int nz = z.size();
    if (!c || !(c->fn || c->aux)) {
        if (nz) zdot = 0.0; /* no callback: the auxiliary states rest */
        return;
    }
    ++c->evals;
    const int nu = s.getNU();
    std::fill(c->tau.begin(), c->tau.end(), 0.0);
    c->view.cur = &s;
    int rc;
    {
        /* the callback is the user's code, not the bridge's call into Simbody */
        const QuietConsole::Pause user_code;
        if (c->aux) {
            for (int i = 0; i < nz; ++i)
                c->z[(size_t)i] = z[i];
            std::fill(c->zdot.begin(), c->zdot.end(), 0.0);
            rc = c->aux(c->user, c->model, &c->view, c->z.data(), c->tau.data(), c->zdot.data());
        } else {
            rc = c->fn(c->user, c->model, &c->view, c->tau.data());
        }
    }
    c->view.cur = nullptr;
    if (rc != 0) {
        c->rc = rc;
        c->t_fail = s.getTime();
        throw CallbackStop{rc};
    }
    bool finite = true;
    for (int i = 0; i < nu; ++i)
        finite = finite && std::isfinite(c->tau[(size_t)i]);
    for (int i = 0; c->aux && i < nz; ++i)
        finite = finite && std::isfinite(c->zdot[(size_t)i]);
    if (!finite) {
        c->rc = TLBF_ENUMERIC;
        c->t_fail = s.getTime();
        throw CallbackStop{TLBF_ENUMERIC};
    }
    for (int i = 0; i < nu; ++i)
        mobilityForces[i] += c->tau[(size_t)i];
    for (int i = 0; i < nz; ++i)
        zdot[i] = c->aux ? c->zdot[(size_t)i] : 0.0;
}

} // namespace

BridgeForces::BridgeForces(const Vec3 &g, std::vector<double> mass, std::vector<Vec3> com)
    : ForceSubsystem::Guts("tlbf bridge forces", "1.0"), g_(g), mass_(std::move(mass)),
      com_(std::move(com))
{
}

BridgeForces *BridgeForces::cloneImpl() const
{
    return new BridgeForces(*this);
}

int BridgeForces::realizeSubsystemTopologyImpl(State &s) const
{
    appliedIx_ = allocateDiscreteVariable(s, Stage::Dynamics, new Value<Vector>(Vector()));
    /* The integrator is bookkeeping, not physics: changing it invalidates
     * nothing below Report, so a state handed back from an integrator keeps
     * its realized cache (as before, the forces its callback computed). */
    integratorIx_ = allocateDiscreteVariable(s, Stage::Report, new Value<IntegContext *>(nullptr));
    auxCountIx_ = allocateDiscreteVariable(s, Stage::Model, new Value<int>(0));
    return 0;
}

int BridgeForces::realizeSubsystemModelImpl(State &s) const
{
    const int nz = Value<int>::downcast(getDiscreteVariable(s, auxCountIx_)).get();
    if (nz > 0) allocateZ(s, Vector(nz, 0.0));
    return 0;
}

int BridgeForces::auxCount(const State &s) const
{
    return Value<int>::downcast(getDiscreteVariable(s, auxCountIx_)).get();
}

void BridgeForces::setAuxCount(State &s, int nz) const
{
    Value<int>::updDowncast(updDiscreteVariable(s, auxCountIx_)).upd() = nz;
}

void BridgeForces::gravityForces(const State &s, Vector_<SpatialVec> &F) const
{
    const SimbodyMatterSubsystem &matter = getMultibodySystem().getMatterSubsystem();
    const int nb = matter.getNumBodies();
    if (F.size() != nb) F.resize(nb);
    F[0] = SpatialVec(Vec3(0), Vec3(0));
    for (int i = 1; i < nb; ++i) {
        const Transform &X = matter.getMobilizedBody(MobilizedBodyIndex(i)).getBodyTransform(s);
        const Vec3 f = mass_[(size_t)i] * g_;
        F[i] = SpatialVec((X.R() * com_[(size_t)i]) % f, f);
    }
}

Real BridgeForces::potential(const State &s) const
{
    const SimbodyMatterSubsystem &matter = getMultibodySystem().getMatterSubsystem();
    Real V = 0;
    for (int i = 1; i < matter.getNumBodies(); ++i) {
        const Transform &X = matter.getMobilizedBody(MobilizedBodyIndex(i)).getBodyTransform(s);
        V -= mass_[(size_t)i] * dot(g_, X * com_[(size_t)i]);
    }
    return V;
}

Real BridgeForces::calcPotentialEnergy(const State &s) const
{
    return potential(s);
}

void BridgeForces::setApplied(State &s, const double *tau, int nu) const
{
    Vector &v = Value<Vector>::updDowncast(updDiscreteVariable(s, appliedIx_)).upd();
    if (!tau) {
        v.resize(0);
        return;
    }
    if (v.size() != nu) v.resize(nu);
    for (int i = 0; i < nu; ++i)
        v[i] = tau[i];
}

void BridgeForces::attachIntegrator(State &s, IntegContext *c) const
{
    Value<IntegContext *>::updDowncast(updDiscreteVariable(s, integratorIx_)).upd() = c;
}

int BridgeForces::realizeSubsystemDynamicsImpl(const State &s) const
{
    const MultibodySystem &mbs = getMultibodySystem();
    const SimbodyMatterSubsystem &matter = mbs.getMatterSubsystem();
    Vector_<SpatialVec> &F = mbs.updRigidBodyForces(s, Stage::Dynamics);
    Vector &f = mbs.updMobilityForces(s, Stage::Dynamics);
    for (int i = 1; i < matter.getNumBodies(); ++i) {
        const Transform &X = matter.getMobilizedBody(MobilizedBodyIndex(i)).getBodyTransform(s);
        const Vec3 fi = mass_[(size_t)i] * g_;
        F[i] += SpatialVec((X.R() * com_[(size_t)i]) % fi, fi);
    }
    const Vector &applied = Value<Vector>::downcast(getDiscreteVariable(s, appliedIx_)).get();
    if (applied.size() == f.size()) f += applied;
    add_callback_forces(Value<IntegContext *>::downcast(getDiscreteVariable(s, integratorIx_)).get(),
                        s, getZ(s), updZDot(s), f);
    return 0;
}

} // namespace tlbf_bridge
