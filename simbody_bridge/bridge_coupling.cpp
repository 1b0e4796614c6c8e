/* bridge_coupling.cpp - the bridge's coupling constraint: every coupling
 * phi_r = q_dep(r) - f_r(q_indep(r)) = 0 of a model as one holonomic
 * Constraint::Custom (measured 1.5x faster than one CoordinateCoupler per
 * row). Velocity and acceleration errors are the exact time derivatives; the
 * generalized constraint force of row r is lambda_r d phi_r / dq
 * (docs/math.md sec. 2). */
#include "bridge_internal.hpp"

namespace tlbf_bridge
{

CouplingConstraint::CouplingConstraint(SimbodyMatterSubsystem &matter,
                                       const std::vector<CouplingRec> &recs,
                                       const std::vector<int> &qbody, const std::vector<int> &qoff)
    : Implementation(matter, (int)recs.size(), 0, 0)
{
    std::vector<int> cmi(matter.getNumBodies(), -1);
    auto ref = [&](int q) {
        const int b = qbody[q];
        if (cmi[b] < 0)
            cmi[b] = (int)addConstrainedMobilizer(matter.getMobilizedBody(MobilizedBodyIndex(b)));
        Ref r;
        r.mob = ConstrainedMobilizerIndex(cmi[b]);
        r.which = MobilizerQIndex(qoff[q]);
        return r;
    };
    for (const CouplingRec &c : recs) {
        Row r;
        r.dep = ref(c.dep);
        for (int q : c.indep)
            r.indep.push_back(ref(q));
        r.fn = c.fn;
        rows_.push_back(std::move(r));
    }
}

Constraint::Custom::Implementation *CouplingConstraint::clone() const
{
    return new CouplingConstraint(*this);
}

/* Called once at build time (single thread), after realize(Instance) of the
 * default state: the constrained-q layout is fixed by the model (all states
 * use Euler angles). Simbody's getOneQ() & co. look the layout up in the
 * State cache with a dynamic_cast on every call, which was most of the cost
 * of realize(Acceleration) in a profile. */
void CouplingConstraint::setIndices(const Constraint &c, const State &s)
{
    auto fill = [&](Ref &r) {
        const ConstrainedQIndex cq = c.getConstrainedQIndex(s, r.mob, r.which);
        r.cq = (int)cq;
        r.gq = (int)c.getQIndexOfConstrainedQ(s, cq);
    };
    for (Row &row : rows_) {
        fill(row.dep);
        for (Ref &r : row.indep)
            fill(r);
    }
}

void CouplingConstraint::calcPositionErrors(const State &,
                                            const Array_<Transform, ConstrainedBodyIndex> &,
                                            const Array_<Real, ConstrainedQIndex> &cq,
                                            Array_<Real> &perr) const
{
    double x[6];
    for (size_t r = 0; r < rows_.size(); ++r) {
        const Row &row = rows_[r];
        for (size_t k = 0; k < row.indep.size(); ++k)
            x[k] = cq[ConstrainedQIndex(row.indep[k].cq)];
        perr[(unsigned)r] =
            cq[ConstrainedQIndex(row.dep.cq)] - tlbf_function_value(row.fn.get(), x);
    }
}

/* d phi_r/dt = qdot_dep - sum_k df/dx_k qdot_k */
void CouplingConstraint::calcPositionDotErrors(const State &s,
                                               const Array_<SpatialVec, ConstrainedBodyIndex> &,
                                               const Array_<Real, ConstrainedQIndex> &cqd,
                                               Array_<Real> &pverr) const
{
    const Vector &Q = s.getQ();
    double x[6];
    for (size_t r = 0; r < rows_.size(); ++r) {
        const Row &row = rows_[r];
        const int n = (int)row.indep.size();
        for (int k = 0; k < n; ++k)
            x[k] = Q[row.indep[k].gq];
        double v = cqd[ConstrainedQIndex(row.dep.cq)];
        for (int k = 0; k < n; ++k)
            v -= tlbf_function_derivative(row.fn.get(), x, 1, &k) *
                cqd[ConstrainedQIndex(row.indep[k].cq)];
        pverr[(unsigned)r] = v;
    }
}

/* d2 phi_r/dt2 = qddot_dep - sum_k df/dx_k qddot_k - sum_kl d2f/dx_k dx_l qdot_k qdot_l */
void CouplingConstraint::calcPositionDotDotErrors(const State &s,
                                                  const Array_<SpatialVec, ConstrainedBodyIndex> &,
                                                  const Array_<Real, ConstrainedQIndex> &cqdd,
                                                  Array_<Real> &paerr) const
{
    const Vector &Q = s.getQ();
    const Vector &Qd = s.getQDot();
    double x[6], xd[6];
    for (size_t r = 0; r < rows_.size(); ++r) {
        const Row &row = rows_[r];
        const int n = (int)row.indep.size();
        for (int k = 0; k < n; ++k) {
            x[k] = Q[row.indep[k].gq];
            xd[k] = Qd[row.indep[k].gq];
        }
        double a = cqdd[ConstrainedQIndex(row.dep.cq)];
        for (int k = 0; k < n; ++k) {
            a -= tlbf_function_derivative(row.fn.get(), x, 1, &k) *
                cqdd[ConstrainedQIndex(row.indep[k].cq)];
            for (int l = 0; l < n; ++l) {
                const int c[2] = {k, l};
                a -= tlbf_function_derivative(row.fn.get(), x, 2, c) * xd[k] * xd[l];
            }
        }
        paerr[(unsigned)r] = a;
    }
}

void CouplingConstraint::addInPositionConstraintForces(
    const State &s, const Array_<Real> &lambda, Array_<SpatialVec, ConstrainedBodyIndex> &,
    Array_<Real, ConstrainedQIndex> &qForces) const
{
    const Vector &Q = s.getQ();
    double x[6];
    for (size_t r = 0; r < rows_.size(); ++r) {
        const Row &row = rows_[r];
        const int n = (int)row.indep.size();
        for (int k = 0; k < n; ++k)
            x[k] = Q[row.indep[k].gq];
        const Real L = lambda[(unsigned)r];
        qForces[ConstrainedQIndex(row.dep.cq)] += L;
        for (int k = 0; k < n; ++k)
            qForces[ConstrainedQIndex(row.indep[k].cq)] -=
                L * tlbf_function_derivative(row.fn.get(), x, 1, &k);
    }
}

} // namespace tlbf_bridge
