/* bridge_mobilizer.cpp - the bridge's function-based mobilizer: OpenSim's
 * CustomJoint as a Simbody MobilizedBody::Custom,
 *   X_FM(q) = [R(x0,a0) R(x1,a1) R(x2,a2), x3 t0 + x4 t1 + x5 t2],  x_i = f_i(q).
 *
 * Why not MobilizedBody::FunctionBased: in Simbody 3.7 its HDot (hence the
 * Coriolis force b, Jdot u and the constraint bias) assumes that rotation
 * function i depends on mobility i only. It builds Wdot from the angular
 * velocities of "mobility 0" and "mobilities 0..1" instead of those of
 * rotations 0 and 0..1. With z rotation = 0.5 q0 + q2 the bridge test
 * measured J udot + Jdot u off by 4e-2 m/s^2 against finite differences.
 * This class has the same kinematics with the exact derivative
 * (docs/math.md sec. 2):
 *   omega = W thetadot, W = [a0, R1 a1, R2 a2], R1 = R(x0,a0), R2 = R1 R(x1,a1)
 *   Wdot  = [0, w1 x R1 a1, w2 x R2 a2],  w1 = a0 x0dot, w2 = w1 + R1 a1 x1dot
 *   H = [W Fq_rot; A_t Fq_tr],  Hdot = [Wdot Fq_rot + W Fqdot_rot; A_t Fqdot_tr]
 * where Fq = d x / d q and Fqdot = d/dt Fq. qdot = u (the default N).
 * The functions are evaluated by core/base/function.c, as on the C side. */
#include "bridge_internal.hpp"

namespace tlbf_bridge
{

FunctionJoint::FunctionJoint(SimbodyMatterSubsystem &matter, int nmob, const AxisRec axes[6])
    : Implementation(matter, nmob, nmob, 0), matter_(&matter), n_(nmob)
{
    for (int i = 0; i < 6; ++i)
        ax_[i] = axes[i];
}

MobilizedBody::Custom::Implementation *FunctionJoint::clone() const
{
    return new FunctionJoint(*this);
}

void FunctionJoint::setIndices(const State &s)
{
    const MobilizedBody &mb = matter_->getMobilizedBody(mb_);
    q0_ = (int)mb.getFirstQIndex(s);
    u0_ = (int)mb.getFirstUIndex(s);
}

Transform FunctionJoint::calcMobilizerTransformFromQ(const State &, int nq, const Real *q) const
{
    double x[6];
    values(q, x);
    (void)nq;
    const Rotation R = Rotation(x[0], UnitVec3(ax_[0].axis, true)) *
        Rotation(x[1], UnitVec3(ax_[1].axis, true)) * Rotation(x[2], UnitVec3(ax_[2].axis, true));
    return Transform(R, x[3] * ax_[3].axis + x[4] * ax_[4].axis + x[5] * ax_[5].axis);
}

SpatialVec FunctionJoint::multiplyByHMatrix(const State &s, int, const Real *u) const
{
    Vec3 Hw[6], Hv[6];
    calcH(qOf(s), Hw, Hv);
    SpatialVec V(Vec3(0), Vec3(0));
    for (int j = 0; j < n_; ++j) {
        V[0] += Hw[j] * u[j];
        V[1] += Hv[j] * u[j];
    }
    return V;
}

void FunctionJoint::multiplyByHTranspose(const State &s, const SpatialVec &F, int, Real *f) const
{
    Vec3 Hw[6], Hv[6];
    calcH(qOf(s), Hw, Hv);
    for (int j = 0; j < n_; ++j)
        f[j] = dot(Hw[j], F[0]) + dot(Hv[j], F[1]);
}

SpatialVec FunctionJoint::multiplyByHDotMatrix(const State &s, int, const Real *u) const
{
    Vec3 Dw[6], Dv[6];
    calcHDot(qOf(s), uOf(s), Dw, Dv);
    SpatialVec A(Vec3(0), Vec3(0));
    for (int j = 0; j < n_; ++j) {
        A[0] += Dw[j] * u[j];
        A[1] += Dv[j] * u[j];
    }
    return A;
}

void FunctionJoint::multiplyByHDotTranspose(const State &s, const SpatialVec &F, int, Real *f) const
{
    Vec3 Dw[6], Dv[6];
    calcHDot(qOf(s), uOf(s), Dw, Dv);
    for (int j = 0; j < n_; ++j)
        f[j] = dot(Dw[j], F[0]) + dot(Dv[j], F[1]);
}

namespace
{
/* The joint's own coordinates an axis function takes, in its order. */
void gather(const AxisRec &a, const Real *q, double *c)
{
    for (int k = 0; k < a.n_args; ++k)
        c[k] = q[a.args[k]];
}
} // namespace

void FunctionJoint::values(const Real *q, double x[6]) const
{
    for (int i = 0; i < 6; ++i) {
        x[i] = 0;
        if (ax_[i].fn) {
            double c[6];
            gather(ax_[i], q, c);
            x[i] = tlbf_function_value(ax_[i].fn.get(), c);
        }
    }
}

/* x, Fq (6 x n, row i = gradient of x_i), and optionally Fqdot */
void FunctionJoint::partials(const Real *q, const Real *u, double x[6], double Fq[6][6],
                             double Fqd[6][6]) const
{
    for (int i = 0; i < 6; ++i) {
        x[i] = 0;
        for (int j = 0; j < 6; ++j) {
            Fq[i][j] = 0;
            if (Fqd) Fqd[i][j] = 0;
        }
        const AxisRec &a = ax_[i];
        if (!a.fn) continue;
        double c[6];
        gather(a, q, c);
        x[i] = tlbf_function_value(a.fn.get(), c);
        for (int k = 0; k < a.n_args; ++k) {
            Fq[i][a.args[k]] = tlbf_function_derivative(a.fn.get(), c, 1, &k);
            if (Fqd)
                for (int l = 0; l < a.n_args; ++l) {
                    const int comp[2] = {k, l};
                    Fqd[i][a.args[k]] +=
                        tlbf_function_derivative(a.fn.get(), c, 2, comp) * u[a.args[l]];
                }
        }
    }
}

void FunctionJoint::rotationColumns(const double x[6], Vec3 W[3]) const
{
    const Rotation R1(x[0], UnitVec3(ax_[0].axis, true));
    const Rotation R2 = R1 * Rotation(x[1], UnitVec3(ax_[1].axis, true));
    W[0] = ax_[0].axis;
    W[1] = R1 * ax_[1].axis;
    W[2] = R2 * ax_[2].axis;
}

void FunctionJoint::calcH(const Real *q, Vec3 Hw[6], Vec3 Hv[6]) const
{
    double x[6], Fq[6][6];
    partials(q, nullptr, x, Fq, nullptr);
    Vec3 W[3];
    rotationColumns(x, W);
    for (int j = 0; j < n_; ++j) {
        Hw[j] = W[0] * Fq[0][j] + W[1] * Fq[1][j] + W[2] * Fq[2][j];
        Hv[j] = ax_[3].axis * Fq[3][j] + ax_[4].axis * Fq[4][j] + ax_[5].axis * Fq[5][j];
    }
}

void FunctionJoint::calcHDot(const Real *q, const Real *u, Vec3 Dw[6], Vec3 Dv[6]) const
{
    double x[6], Fq[6][6], Fqd[6][6];
    partials(q, u, x, Fq, Fqd);
    Vec3 W[3];
    rotationColumns(x, W);
    double xd[3] = {0, 0, 0};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < n_; ++j)
            xd[i] += Fq[i][j] * u[j];
    const Vec3 w1 = W[0] * xd[0];
    const Vec3 w2 = w1 + W[1] * xd[1];
    const Vec3 Wd1 = w1 % W[1], Wd2 = w2 % W[2];
    for (int j = 0; j < n_; ++j) {
        Dw[j] = Wd1 * Fq[1][j] + Wd2 * Fq[2][j] + W[0] * Fqd[0][j] + W[1] * Fqd[1][j] +
            W[2] * Fqd[2][j];
        Dv[j] = ax_[3].axis * Fqd[3][j] + ax_[4].axis * Fqd[4][j] + ax_[5].axis * Fqd[5][j];
    }
}

} // namespace tlbf_bridge
