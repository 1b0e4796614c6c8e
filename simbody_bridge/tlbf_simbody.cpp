/* tlbf_simbody.cpp - the C binding of Simbody 3.7 declared in tlbf_simbody.h.
 *
 * Layout: a builder that only records plain data and validates it (so that
 * Simbody, whose Debian build has assertions compiled in, never sees input it
 * would abort on), tlbf_sb_build that turns the record into a
 * MultibodySystem, states that wrap a SimTK::State plus per-state
 * workspaces, the dynamics queries, and the integrator.
 *
 * Every extern "C" entry point catches every C++ exception (TLBF_ESIMBODY with
 * Simbody's message, TLBF_ENOMEM for bad_alloc). */
/* Debian's Simbody 3.7 is compiled WITHOUT NDEBUG, and the layout of inline
 * State classes depends on it (StateImpl.h: CacheEntryInfo has debug-only
 * members). A translation unit built with -DNDEBUG (CMake's Release and
 * RelWithDebInfo) therefore corrupts memory inside Simbody (measured: a
 * segfault in realizeTopology). Every C++ file that includes Simbody's
 * headers must undefine NDEBUG first. */
#undef NDEBUG
#include "tlbf_simbody.h"

/* GCC 12 reports false -Warray-bounds positives inside Simbody's Vec/Mat
 * templates (strided element loops) once they are inlined here. */
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
#include <Simbody.h>

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <exception>
#include <iostream>
#include <limits>
#include <memory>
#include <mutex>
#include <new>
#include <string>
#include <vector>

using namespace SimTK;

/* ============================================================ helpers */

namespace {

/* Simbody (CablePath in particular) writes to std::cout; nothing in tlbf is
 * C++ besides this bridge, so the streams are muted once, process-wide
 * (badbit makes every insertion a cheap no-op). Thread-safe through
 * call_once. */
void silence_console()
{
    static std::once_flag once;
    std::call_once(once, [] {
        std::cout.setstate(std::ios::badbit);
        std::cerr.setstate(std::ios::badbit);
        std::clog.setstate(std::ios::badbit);
    });
}

/* Exception thrown from inside the force element to stop an integration when
 * the user's callback fails; caught in tlbf_sb_integrator_step_to. */
struct CallbackStop {
    int code;
};

int fail(tlbf_error *err, int code, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

int fail(tlbf_error *err, int code, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        err->code = code;
        vsnprintf(err->message, sizeof err->message, fmt, ap);
        va_end(ap);
    }
    return code;
}

/* Trim Simbody's multi-line exception text to something that fits. */
int fail_exception(tlbf_error *err, const char *where, const std::exception &e)
{
    if (dynamic_cast<const std::bad_alloc *>(&e))
        return fail(err, TLBF_ENOMEM, "%s: out of memory", where);
    return fail(err, TLBF_ESIMBODY, "%s: Simbody: %s", where, e.what());
}

#define TLBF_SB_TRY try {
#define TLBF_SB_CATCH(where)                                                    \
    }                                                                           \
    catch (const CallbackStop &stop) {                                          \
        return fail(err, stop.code, "%s: force callback returned %d", where,    \
                    stop.code);                                                 \
    }                                                                           \
    catch (const std::exception &e) {                                           \
        return fail_exception(err, where, e);                                   \
    }                                                                           \
    catch (...) {                                                               \
        return fail(err, TLBF_ESIMBODY, "%s: unknown C++ exception", where);    \
    }

bool finite3(const double v[3])
{
    return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

/* Number of q (== u, Euler angles for ball/free) of a joint type. */
int joint_dofs(const tlbf_sb_joint &j)
{
    switch (j.type) {
    case TLBF_SB_WELD: return 0;
    case TLBF_SB_PIN: return 1;
    case TLBF_SB_UNIVERSAL: return 2;
    case TLBF_SB_GIMBAL: return 3;
    case TLBF_SB_BALL: return 3;
    case TLBF_SB_FREE: return 6;
    case TLBF_SB_FUNCTION: return j.n_mobilities;
    default: return -1;
    }
}

/* Validate a tlbf transform (finite, R a proper rotation to 1e-6) and
 * convert it, re-orthonormalizing R to machine precision. */
int to_transform(const tlbf_sb_transform &X, Transform &out, const char *what,
                 const std::string &body, tlbf_error *err)
{
    for (int i = 0; i < 9; ++i)
        if (!std::isfinite(X.R[i]))
            return fail(err, TLBF_ENUMERIC, "body '%s': %s rotation entry %d is %g (not finite)",
                        body.c_str(), what, i, X.R[i]);
    if (!finite3(X.p))
        return fail(err, TLBF_ENUMERIC, "body '%s': %s position (%g, %g, %g) is not finite",
                    body.c_str(), what, X.p[0], X.p[1], X.p[2]);
    Mat33 R;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            R(i, j) = X.R[i + 3 * j];
    const Mat33 E = ~R * R - Mat33(1);
    double worst = 0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            worst = std::max(worst, std::fabs(E(i, j)));
    if (worst > 1e-6 || det(R) <= 0)
        return fail(err, TLBF_EINVAL,
                    "body '%s': %s rotation is not a proper rotation matrix "
                    "(|R^T R - I| = %.3g, det = %.6g)", body.c_str(), what, worst, det(R));
    Rotation rot;
    rot.setRotationFromApproximateMat33(R);
    out = Transform(rot, Vec3(X.p[0], X.p[1], X.p[2]));
    return TLBF_OK;
}

/* Physical inertia about the mass centre: finite, positive semi-definite,
 * principal moments obeying the triangle inequality (checked on the
 * diagonal and the product bounds Simbody itself checks, with a small
 * relative slack so that rounding in a file does not reject it). */
int check_inertia(const double I[6], const std::string &body, tlbf_error *err)
{
    for (int k = 0; k < 6; ++k)
        if (!std::isfinite(I[k]))
            return fail(err, TLBF_ENUMERIC, "body '%s': inertia entry %d is %g (not finite)",
                        body.c_str(), k, I[k]);
    const double xx = I[0], yy = I[1], zz = I[2], xy = I[3], xz = I[4], yz = I[5];
    const double scale = std::max(std::fabs(xx) + std::fabs(yy) + std::fabs(zz), 1e-300);
    /* Simbody's own tolerance (Inertia::errChk, compiled into the Debian
     * build): sqrt(eps) max(trace, 1) for the triangle and product bounds,
     * SignificantReal for negative moments. Accepting exactly what Simbody
     * accepts keeps rounding in model files from being rejected here and
     * rejects, with a message, what Simbody would throw on. */
    const double slop = std::sqrt(std::numeric_limits<double>::epsilon()) * std::max(scale, 1.0);
    const double neg = 1e-14;
    if (xx < -neg || yy < -neg || zz < -neg)
        return fail(err, TLBF_ENUMERIC,
                    "body '%s': negative moment of inertia (Ixx %g, Iyy %g, Izz %g)",
                    body.c_str(), xx, yy, zz);
    if (xx + yy + slop < zz || xx + zz + slop < yy || yy + zz + slop < xx)
        return fail(err, TLBF_ENUMERIC,
                    "body '%s': moments of inertia (%g, %g, %g) violate the triangle "
                    "inequality (no rigid body has them)", body.c_str(), xx, yy, zz);
    if (xx + slop < 2 * std::fabs(yz) || yy + slop < 2 * std::fabs(xz) ||
        zz + slop < 2 * std::fabs(xy))
        return fail(err, TLBF_ENUMERIC,
                    "body '%s': products of inertia (%g, %g, %g) too large for the moments "
                    "(%g, %g, %g)", body.c_str(), xy, xz, yz, xx, yy, zz);
    /* positive semi-definite: all principal minors >= 0 (relative slack) */
    const double m2a = xx * yy - xy * xy, m2b = xx * zz - xz * xz, m2c = yy * zz - yz * yz;
    const double d3 = xx * (yy * zz - yz * yz) - xy * (xy * zz - yz * xz) + xz * (xy * yz - yy * xz);
    const double s2 = 1e-9 * scale * scale, s3 = 1e-9 * scale * scale * scale;
    if (m2a < -s2 || m2b < -s2 || m2c < -s2 || d3 < -s3)
        return fail(err, TLBF_ENUMERIC,
                    "body '%s': inertia matrix is not positive semi-definite", body.c_str());
    return TLBF_OK;
}

/* Type test on a caller's function without loading an out-of-range enum
 * (undefined in C++; the evaluator validates the type itself). */
bool is_constant(const tlbf_function *f)
{
    int t;
    static_assert(sizeof t == sizeof f->type, "enum size");
    std::memcpy(&t, &f->type, sizeof t);
    return t == TLBF_FN_CONSTANT;
}

/* Owned deep copy of a tlbf_function (prepared), shared by the Simbody
 * Function wrappers (read-only after build, so safe across threads). */
struct FnDeleter {
    void operator()(tlbf_function *f) const
    {
        tlbf_function_free(f);
        delete f;
    }
};
using FnPtr = std::shared_ptr<tlbf_function>;

int copy_function(const tlbf_function *src, FnPtr &out, const char *what, tlbf_error *err)
{
    std::unique_ptr<tlbf_function> f(new tlbf_function());
    std::memset(f.get(), 0, sizeof *f);
    tlbf_error e{};
    int rc = tlbf_function_copy(f.get(), src, &e);
    if (rc == TLBF_OK)
        rc = tlbf_function_prepare(f.get(), &e);
    if (rc != TLBF_OK) {
        tlbf_function_free(f.get());
        return fail(err, rc, "%s: %s", what, e.message);
    }
    out = FnPtr(f.release(), FnDeleter());
    return TLBF_OK;
}

/* A SimTK::Function evaluated by tlbf's own evaluator (core/base/function.c),
 * so that the bridge and the C side compute the same numbers. */
class TlbfFunction : public SimTK::Function {
public:
    TlbfFunction(FnPtr f, int nargs) : f_(std::move(f)), nargs_(nargs) {}
    Real calcValue(const Vector &x) const override
    {
        double buf[6] = {0, 0, 0, 0, 0, 0};
        for (int i = 0; i < nargs_ && i < 6; ++i)
            buf[i] = x[i];
        return tlbf_function_value(f_.get(), buf);
    }
    Real calcDerivative(const Array_<int> &comp, const Vector &x) const override
    {
        const int order = (int)comp.size();
        if (order < 1)
            return calcValue(x);
        if (order > 3)
            return 0.0; /* every tlbf function is at most cubic piecewise */
        double buf[6] = {0, 0, 0, 0, 0, 0};
        for (int i = 0; i < nargs_ && i < 6; ++i)
            buf[i] = x[i];
        int c[3] = {comp[0], order > 1 ? comp[1] : 0, order > 2 ? comp[2] : 0};
        return tlbf_function_derivative(f_.get(), buf, order, c);
    }
    int getArgumentSize() const override { return nargs_; }
    int getMaxDerivativeOrder() const override { return 3; }
    SimTK::Function *clone() const override { return new TlbfFunction(*this); }

private:
    FnPtr f_;
    int nargs_;
};

/* ------------------------------------------------ function-based joints */

/* OpenSim's CustomJoint as a Simbody Custom mobilizer: X_FM(q) =
 * [R(x0,a0) R(x1,a1) R(x2,a2), x3 t0 + x4 t1 + x5 t2] with x_i = f_i(q).
 *
 * Why not MobilizedBody::FunctionBased: in Simbody 3.7 its HDot (hence the
 * Coriolis force b, Jdot u and the constraint bias) assumes that rotation
 * function i depends on mobility i only. It builds Wdot from the angular
 * velocities of "mobility 0" and "mobilities 0..1" instead of those of
 * rotations 0 and 0..1. With z rotation = 0.5 q0 + q2 the bridge test
 * measured J udot + Jdot u off by 4e-2 m/s^2 against finite differences.
 * This class has the same kinematics with the exact derivative:
 *   omega = W thetadot, W = [a0, R1 a1, R2 a2], R1 = R(x0,a0), R2 = R1 R(x1,a1)
 *   Wdot  = [0, w1 x R1 a1, w2 x R2 a2],  w1 = a0 x0dot, w2 = w1 + R1 a1 x1dot
 *   H = [W Fq_rot; A_t Fq_tr],  Hdot = [Wdot Fq_rot + W Fqdot_rot; A_t Fqdot_tr]
 * where Fq = d x / d q and Fqdot = d/dt Fq. qdot = u (the default N). */
class FunctionJoint : public MobilizedBody::Custom::Implementation {
public:
    struct Axis {
        Vec3 dir;
        FnPtr fn;  /* null: x_i = 0 */
        int n_args;
        int args[6];
    };

    FunctionJoint(SimbodyMatterSubsystem &matter, int nmob, const Axis axes[6])
        : Implementation(matter, nmob, nmob, 0), matter_(&matter), n_(nmob)
    {
        for (int i = 0; i < 6; ++i)
            ax_[i] = axes[i];
    }
    Implementation *clone() const override { return new FunctionJoint(*this); }
    void setMobilizedBody(MobilizedBodyIndex mb) { mb_ = mb; }
    /* Once, at build time, after realize(Instance) of the default state. */
    void setIndices(const State &s)
    {
        const MobilizedBody &mb = matter_->getMobilizedBody(mb_);
        q0_ = (int)mb.getFirstQIndex(s);
        u0_ = (int)mb.getFirstUIndex(s);
    }

    Transform calcMobilizerTransformFromQ(const State &, int nq, const Real *q) const override
    {
        double x[6];
        values(q, x);
        (void)nq;
        const Rotation R = Rotation(x[0], UnitVec3(ax_[0].dir, true)) *
                           Rotation(x[1], UnitVec3(ax_[1].dir, true)) *
                           Rotation(x[2], UnitVec3(ax_[2].dir, true));
        return Transform(R, x[3] * ax_[3].dir + x[4] * ax_[4].dir + x[5] * ax_[5].dir);
    }

    SpatialVec multiplyByHMatrix(const State &s, int, const Real *u) const override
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

    void multiplyByHTranspose(const State &s, const SpatialVec &F, int, Real *f) const override
    {
        Vec3 Hw[6], Hv[6];
        calcH(qOf(s), Hw, Hv);
        for (int j = 0; j < n_; ++j)
            f[j] = dot(Hw[j], F[0]) + dot(Hv[j], F[1]);
    }

    SpatialVec multiplyByHDotMatrix(const State &s, int, const Real *u) const override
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

    void multiplyByHDotTranspose(const State &s, const SpatialVec &F, int,
                                 Real *f) const override
    {
        Vec3 Dw[6], Dv[6];
        calcHDot(qOf(s), uOf(s), Dw, Dv);
        for (int j = 0; j < n_; ++j)
            f[j] = dot(Dw[j], F[0]) + dot(Dv[j], F[1]);
    }

private:
    /* first q and u of this mobilizer, fixed per model (set at build) */
    const Real *qOf(const State &s) const { return &s.getQ()[QIndex(q0_)]; }
    const Real *uOf(const State &s) const { return &s.getU()[UIndex(u0_)]; }
    void gather(const Axis &a, const Real *q, double *c) const
    {
        for (int k = 0; k < a.n_args; ++k)
            c[k] = q[a.args[k]];
    }
    void values(const Real *q, double x[6]) const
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
    void partials(const Real *q, const Real *u, double x[6], double Fq[6][6],
                  double Fqd[6][6]) const
    {
        for (int i = 0; i < 6; ++i) {
            x[i] = 0;
            for (int j = 0; j < 6; ++j) {
                Fq[i][j] = 0;
                if (Fqd)
                    Fqd[i][j] = 0;
            }
            const Axis &a = ax_[i];
            if (!a.fn)
                continue;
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
    void rotationColumns(const double x[6], Vec3 W[3]) const
    {
        const Rotation R1(x[0], UnitVec3(ax_[0].dir, true));
        const Rotation R2 = R1 * Rotation(x[1], UnitVec3(ax_[1].dir, true));
        W[0] = ax_[0].dir;
        W[1] = R1 * ax_[1].dir;
        W[2] = R2 * ax_[2].dir;
    }
    void calcH(const Real *q, Vec3 Hw[6], Vec3 Hv[6]) const
    {
        double x[6], Fq[6][6];
        partials(q, nullptr, x, Fq, nullptr);
        Vec3 W[3];
        rotationColumns(x, W);
        for (int j = 0; j < n_; ++j) {
            Hw[j] = W[0] * Fq[0][j] + W[1] * Fq[1][j] + W[2] * Fq[2][j];
            Hv[j] = ax_[3].dir * Fq[3][j] + ax_[4].dir * Fq[4][j] + ax_[5].dir * Fq[5][j];
        }
    }
    void calcHDot(const Real *q, const Real *u, Vec3 Dw[6], Vec3 Dv[6]) const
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
            Dv[j] = ax_[3].dir * Fqd[3][j] + ax_[4].dir * Fqd[4][j] + ax_[5].dir * Fqd[5][j];
        }
    }

    const SimbodyMatterSubsystem *matter_;
    int n_;
    Axis ax_[6];
    MobilizedBodyIndex mb_;
    int q0_ = 0, u0_ = 0;
};

struct AxisRec {
    Vec3 axis;
    FnPtr fn;     /* null: constant 0 */
    int n_args;
    int args[6];
};

struct BodyRec {
    std::string name;
    double mass;
    Vec3 com;
    double inertia[6];
    int parent;
    tlbf_sb_joint_type type;
    Transform X_PF, X_BM;
    int nmob;
    AxisRec axes[6];
    int first_q;
    int nq;
};

struct CouplingRec {
    int dep;
    std::vector<int> indep;
    FnPtr fn;
};

} // namespace

/* ============================================================ handles */

struct tlbf_sb_builder {
    Vec3 gravity;
    bool simbody_function_based = false; /* reference only: see FunctionJoint */
    std::vector<BodyRec> bodies; /* bodies[0] is ground (unused fields) */
    std::vector<CouplingRec> couplings;
    int nq = 0;
};

namespace {
struct IntegContext;
thread_local IntegContext *tls_integ = nullptr;
class BridgeForces;
} // namespace

struct tlbf_sb_model {
    MultibodySystem sys;
    SimbodyMatterSubsystem matter;
    ForceSubsystem forces;           /* handle; its guts are *fg */
    const BridgeForces *fg = nullptr;
    State defaultState;
    int nq = 0, nu = 0, nc = 0, nb = 0;
    std::vector<std::string> names;
    std::vector<int> first_q, body_nq;
    std::vector<int> qmap;         /* bridge q index -> Simbody QIndex */
    bool qmap_identity = true;
    std::vector<int> dep_q;        /* dependent coordinate of each coupling row */
    std::vector<char> dep_qdot_is_u; /* its u is its qdot (not a ball/free angle) */
    std::vector<CouplingRec> coup;   /* the coupling rows, for the analytic Phi */
    bool analytic_phi = false;       /* every coupled coordinate has u == qdot */
    tlbf_sb_model() : matter(sys) {}
};

struct tlbf_sb_state {
    State own;
    const State *cur = nullptr;   /* &own, or the integrator's state for a view */
    bool view = false;
    bool applied_set = false;     /* applied mobility forces are non-zero */
    /* workspaces sized at creation: no allocation in per-step calls */
    Matrix mat;
    Vector vec, vec2, vec3, qvec;
    Vector_<SpatialVec> bodyF;
    const State &st() const { return *cur; }
};

namespace {

/* ------------------------------------------------- the coupling constraint */

/* All couplings q_dep - f(q_indep) = 0 as one holonomic Custom constraint
 * (measured 1.5x faster than one CoordinateCoupler per row). Velocity and
 * acceleration errors are the exact time derivatives; the generalized
 * constraint force of row r is lambda_r * d perr_r / dq. */
class CouplingConstraint : public Constraint::Custom::Implementation {
public:
    struct Ref {
        ConstrainedMobilizerIndex mob;
        MobilizerQIndex which;
        int cq = -1; /* ConstrainedQIndex, set by setIndices */
        int gq = -1; /* global QIndex */
    };
    struct Row {
        Ref dep;
        std::vector<Ref> indep;
        FnPtr fn;
    };

    CouplingConstraint(SimbodyMatterSubsystem &matter, const std::vector<CouplingRec> &recs,
                       const std::vector<int> &qbody, const std::vector<int> &qoff)
        : Implementation(matter, (int)recs.size(), 0, 0)
    {
        std::vector<int> cmi(matter.getNumBodies(), -1);
        auto ref = [&](int q) {
            const int b = qbody[q];
            if (cmi[b] < 0)
                cmi[b] = (int)addConstrainedMobilizer(
                    matter.getMobilizedBody(MobilizedBodyIndex(b)));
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
    Implementation *clone() const override { return new CouplingConstraint(*this); }

    /* Called once at build time (single thread), after realize(Instance) of
     * the default state: the constrained-q layout is fixed by the model (all
     * states use Euler angles). Simbody's getOneQ() & co. look the layout up
     * in the State cache with a dynamic_cast on every call, which was most of
     * the cost of realize(Acceleration) in a profile. */
    void setIndices(const Constraint &c, const State &s)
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

    void calcPositionErrors(const State &, const Array_<Transform, ConstrainedBodyIndex> &,
                            const Array_<Real, ConstrainedQIndex> &cq,
                            Array_<Real> &perr) const override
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

    void calcPositionDotErrors(const State &s, const Array_<SpatialVec, ConstrainedBodyIndex> &,
                               const Array_<Real, ConstrainedQIndex> &cqd,
                               Array_<Real> &pverr) const override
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

    void calcPositionDotDotErrors(const State &s,
                                  const Array_<SpatialVec, ConstrainedBodyIndex> &,
                                  const Array_<Real, ConstrainedQIndex> &cqdd,
                                  Array_<Real> &paerr) const override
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

    void addInPositionConstraintForces(const State &s, const Array_<Real> &lambda,
                                       Array_<SpatialVec, ConstrainedBodyIndex> &,
                                       Array_<Real, ConstrainedQIndex> &qForces) const override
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

private:
    std::vector<Row> rows_;
};

/* ------------------------------------------------------ the force callback */

struct IntegContext {
    tlbf_sb_force_fn fn = nullptr;
    void *user = nullptr;
    const tlbf_sb_model *model = nullptr;
    tlbf_sb_state view;
    std::vector<double> tau;
    int rc = 0;
    double t_fail = 0;
    long evals = 0;
};

/* The bridge's whole force model as one ForceSubsystem: uniform gravity
 * (at each mass centre), applied generalized forces stored per State (for
 * tlbf_sb_forward_dynamics) and the generalized forces of the integrator
 * currently stepping on this thread (tls_integ, for the force callback).
 *
 * Why not GeneralForceSubsystem + Force::Gravity + Force::Custom: Simbody
 * 3.7's GeneralForceSubsystem keeps ONE mutable CalcForcesTask (holding
 * pointers to the State being realized) and one ParallelExecutor per
 * System, so two threads realizing Dynamics on one System at the same time
 * race (measured here: two integrators on two threads differed from serial
 * runs by up to 3e-7 in q, and a forward-dynamics loop by 1e2 in udot, in
 * most runs). Everything here lives in the State or is read-only. */
class BridgeForces : public ForceSubsystem::Guts {
public:
    BridgeForces(const Vec3 &g, std::vector<double> mass, std::vector<Vec3> com)
        : ForceSubsystem::Guts("tlbf bridge forces", "1.0"), g_(g), mass_(std::move(mass)),
          com_(std::move(com))
    {
    }
    BridgeForces *cloneImpl() const override { return new BridgeForces(*this); }

    int realizeSubsystemTopologyImpl(State &s) const override
    {
        appliedIx_ = allocateDiscreteVariable(s, Stage::Dynamics, new Value<Vector>(Vector()));
        return 0;
    }

    /* Gravity as spatial forces at the body origins, in Ground (Position). */
    void gravityForces(const State &s, Vector_<SpatialVec> &F) const
    {
        const SimbodyMatterSubsystem &matter = getMultibodySystem().getMatterSubsystem();
        const int nb = matter.getNumBodies();
        if (F.size() != nb)
            F.resize(nb);
        F[0] = SpatialVec(Vec3(0), Vec3(0));
        for (int i = 1; i < nb; ++i) {
            const Transform &X = matter.getMobilizedBody(MobilizedBodyIndex(i)).getBodyTransform(s);
            const Vec3 f = mass_[(size_t)i] * g_;
            F[i] = SpatialVec((X.R() * com_[(size_t)i]) % f, f);
        }
    }

    Real potential(const State &s) const
    {
        const SimbodyMatterSubsystem &matter = getMultibodySystem().getMatterSubsystem();
        Real V = 0;
        for (int i = 1; i < matter.getNumBodies(); ++i) {
            const Transform &X = matter.getMobilizedBody(MobilizedBodyIndex(i)).getBodyTransform(s);
            V -= mass_[(size_t)i] * dot(g_, X * com_[(size_t)i]);
        }
        return V;
    }

    Real calcPotentialEnergy(const State &s) const override { return potential(s); }

    void setApplied(State &s, const double *tau, int nu) const
    {
        Vector &v = Value<Vector>::updDowncast(updDiscreteVariable(s, appliedIx_)).upd();
        if (!tau) {
            v.resize(0);
            return;
        }
        if (v.size() != nu)
            v.resize(nu);
        for (int i = 0; i < nu; ++i)
            v[i] = tau[i];
    }

    int realizeSubsystemDynamicsImpl(const State &s) const override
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
        if (applied.size() == f.size())
            f += applied;
        callback(s, f);
        return 0;
    }

private:
    static void callback(const State &s, Vector &mobilityForces)
    {
        IntegContext *c = tls_integ;
        if (!c || !c->fn)
            return;
        ++c->evals;
        const int nu = s.getNU();
        std::fill(c->tau.begin(), c->tau.end(), 0.0);
        c->view.cur = &s;
        const int rc = c->fn(c->user, c->model, &c->view, c->tau.data());
        c->view.cur = nullptr;
        if (rc != 0) {
            c->rc = rc;
            c->t_fail = s.getTime();
            throw CallbackStop{rc};
        }
        for (int i = 0; i < nu; ++i) {
            if (!std::isfinite(c->tau[(size_t)i])) {
                c->rc = TLBF_ENUMERIC;
                c->t_fail = s.getTime();
                throw CallbackStop{TLBF_ENUMERIC};
            }
            mobilityForces[i] += c->tau[(size_t)i];
        }
    }

    Vec3 g_;
    std::vector<double> mass_;
    std::vector<Vec3> com_;
    mutable DiscreteVariableIndex appliedIx_;
};

/* ------------------------------------------------------------ validation */

int check_model_state(const tlbf_sb_model *m, const tlbf_sb_state *s, const char *where,
                      tlbf_error *err)
{
    if (!m || !s)
        return fail(err, TLBF_EINVAL, "%s: NULL model or state", where);
    if (!s->cur)
        return fail(err, TLBF_EINVAL,
                    "%s: the state is a callback view used outside its callback", where);
    return TLBF_OK;
}

int check_body(const tlbf_sb_model *m, int body, const char *where, tlbf_error *err)
{
    if (body < 0 || body >= m->nb)
        return fail(err, TLBF_EINVAL, "%s: body index %d out of range (0..%d)", where, body,
                    m->nb - 1);
    return TLBF_OK;
}

/* check_model_state, and the query's output array is given. */
int check_query(const tlbf_sb_model *m, const tlbf_sb_state *s, const void *out,
                const char *where, tlbf_error *err)
{
    const int rc = check_model_state(m, s, where, err);
    if (rc)
        return rc;
    if (!out)
        return fail(err, TLBF_EINVAL, "%s: NULL output", where);
    return TLBF_OK;
}

/* check_model_state, and the state may be changed (it is not the read-only
 * view a force callback gets): every entry point that writes the state. */
int check_writable(const tlbf_sb_model *m, const tlbf_sb_state *s, const char *where,
                   tlbf_error *err)
{
    const int rc = check_model_state(m, s, where, err);
    if (rc)
        return rc;
    if (s->view)
        return fail(err, TLBF_EINVAL,
                    "%s: the state passed to a force callback is read-only", where);
    return TLBF_OK;
}

/* A caller's input vector v[0..n): present when n > 0, and finite. */
int check_input(const double *v, int n, const char *name, const char *where, tlbf_error *err)
{
    if (n && !v)
        return fail(err, TLBF_EINVAL, "%s: NULL %s", where, name);
    for (int i = 0; i < n; ++i)
        if (!std::isfinite(v[i]))
            return fail(err, TLBF_ENUMERIC, "%s: %s[%d] is %g (not finite)", where, name, i,
                        v[i]);
    return TLBF_OK;
}

void realize(const tlbf_sb_model *m, const tlbf_sb_state *s, Stage stage)
{
    if (s->st().getSystemStage() < stage)
        m->sys.realize(s->st(), stage);
}

void copy_out(const Matrix &A, double *out)
{
    const int r = A.nrow(), c = A.ncol();
    for (int j = 0; j < c; ++j)
        for (int i = 0; i < r; ++i)
            out[i + (size_t)r * j] = A(i, j);
}

/* The first n entries of v (a workspace may be longer than the result). */
void copy_out(const Vector &v, int n, double *out)
{
    for (int i = 0; i < n; ++i)
        out[i] = v[i];
}

/* Gram-Schmidt completion of a joint's axis triple. Axes driven by a
 * non-constant function must be linearly independent (else H loses rank);
 * axes with a constant function (OpenSim's locked coordinates and fixed
 * offsets) keep their direction; axes without a function are filled with
 * unit vectors orthogonal to the varying ones. Returns false (err filled)
 * when the varying axes are dependent. */
bool complete_axes(AxisRec *ax, const std::string &body, const char *kind, tlbf_error *err)
{
    Vec3 basis[3];
    int nb = 0;
    for (int i = 0; i < 3; ++i) {
        if (!ax[i].fn || ax[i].fn->type == TLBF_FN_CONSTANT)
            continue;
        Vec3 v = ax[i].axis;
        for (int k = 0; k < nb; ++k)
            v -= dot(v, basis[k]) * basis[k];
        if (v.norm() < 1e-6) {
            fail(err, TLBF_EINVAL,
                 "body '%s': function joint %s axis %d is parallel to another used axis",
                 body.c_str(), kind, i);
            return false;
        }
        basis[nb++] = v / v.norm();
    }
    const Vec3 cand[3] = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
    for (int i = 0; i < 3; ++i) {
        if (ax[i].fn)
            continue;
        /* keep a given unused axis if it is independent, else pick one */
        Vec3 best(0);
        double bestn = 0;
        for (int c = -1; c < 3; ++c) {
            Vec3 v = c < 0 ? ax[i].axis : cand[c];
            if (!(v.norm() > 0))
                continue;
            v = v / v.norm();
            for (int k = 0; k < nb; ++k)
                v -= dot(v, basis[k]) * basis[k];
            const double n = v.norm();
            if (c < 0 && n > 1e-3) {
                best = v;
                bestn = n;
                break;
            }
            if (n > bestn) {
                best = v;
                bestn = n;
            }
        }
        best = best / bestn;
        basis[nb++] = best;
        ax[i].axis = best;
    }
    return true;
}

} // namespace

/* ============================================================ building */

extern "C" int tlbf_sb_builder_create(const double gravity[3], tlbf_sb_builder **b,
                                      tlbf_error *err)
{
    TLBF_SB_TRY
    if (!b)
        return fail(err, TLBF_EINVAL, "tlbf_sb_builder_create: NULL output");
    *b = nullptr;
    if (gravity && !finite3(gravity))
        return fail(err, TLBF_ENUMERIC, "tlbf_sb_builder_create: gravity (%g, %g, %g) is not finite",
                    gravity[0], gravity[1], gravity[2]);
    silence_console();
    std::unique_ptr<tlbf_sb_builder> nb(new tlbf_sb_builder());
    nb->gravity = gravity ? Vec3(gravity[0], gravity[1], gravity[2]) : Vec3(0);
    BodyRec ground{};
    ground.name = "ground";
    nb->bodies.push_back(ground);
    *b = nb.release();
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_builder_create")
}

extern "C" int tlbf_sb_builder_use_simbody_function_based(tlbf_sb_builder *b, int enable)
{
    if (!b)
        return TLBF_EINVAL;
    b->simbody_function_based = enable != 0;
    return TLBF_OK;
}

extern "C" void tlbf_sb_builder_free(tlbf_sb_builder *b)
{
    try {
        delete b;
    } catch (...) {
    }
}

extern "C" int tlbf_sb_add_body(tlbf_sb_builder *b, const char *name, double mass,
                                const double mass_center[3], const double inertia[6], int parent,
                                const tlbf_sb_joint *joint, int *body_index, int *first_q,
                                tlbf_error *err)
{
    TLBF_SB_TRY
    if (!b || !mass_center || !inertia || !joint)
        return fail(err, TLBF_EINVAL, "tlbf_sb_add_body: NULL argument");
    const int index = (int)b->bodies.size();
    BodyRec r{};
    r.name = name && *name ? std::string(name) : "body" + std::to_string(index);
    const char *bn = r.name.c_str();
    if (!std::isfinite(mass))
        return fail(err, TLBF_ENUMERIC, "body '%s': mass is %g (not finite)", bn, mass);
    if (mass < 0)
        return fail(err, TLBF_ENUMERIC, "body '%s': negative mass %g", bn, mass);
    if (!finite3(mass_center))
        return fail(err, TLBF_ENUMERIC, "body '%s': mass centre (%g, %g, %g) is not finite", bn,
                    mass_center[0], mass_center[1], mass_center[2]);
    int rc = check_inertia(inertia, r.name, err);
    if (rc)
        return rc;
    if (parent < 0 || parent >= index)
        return fail(err, TLBF_EINVAL,
                    "body '%s': unknown parent index %d (%s%d bodies added so far)", bn, parent,
                    "0 = ground, 1.. = a body added before; ", index - 1);
    /* read the C enum as an int: in C++ loading an out-of-range enum value
     * is undefined (UBSan flags it), in C any int may arrive */
    int jtype;
    static_assert(sizeof jtype == sizeof joint->type, "enum size");
    std::memcpy(&jtype, &joint->type, sizeof jtype);
    if (jtype < TLBF_SB_WELD || jtype > TLBF_SB_FUNCTION)
        return fail(err, TLBF_EINVAL, "body '%s': unknown joint type %d", bn, jtype);
    r.mass = mass;
    r.com = Vec3(mass_center[0], mass_center[1], mass_center[2]);
    std::memcpy(r.inertia, inertia, sizeof r.inertia);
    r.parent = parent;
    r.type = joint->type;
    if ((rc = to_transform(joint->X_PF, r.X_PF, "joint X_PF", r.name, err)) ||
        (rc = to_transform(joint->X_BM, r.X_BM, "joint X_BM", r.name, err)))
        return rc;
    if (r.type == TLBF_SB_FUNCTION) {
        const int n = joint->n_mobilities;
        if (n < 1 || n > 6)
            return fail(err, TLBF_EINVAL, "body '%s': function joint with %d mobilities (1..6)",
                        bn, n);
        r.nmob = n;
        std::vector<int> used(n, 0);
        for (int a = 0; a < 6; ++a) {
            const tlbf_sb_axis &in = joint->axes[a];
            AxisRec &out = r.axes[a];
            if (!finite3(in.axis))
                return fail(err, TLBF_ENUMERIC, "body '%s': function joint axis %d is not finite",
                            bn, a);
            out.axis = Vec3(in.axis[0], in.axis[1], in.axis[2]);
            out.n_args = 0;
            if (!in.function)
                continue;
            if (!(out.axis.norm() > 1e-12))
                return fail(err, TLBF_EINVAL,
                            "body '%s': function joint axis %d has a function but a zero direction",
                            bn, a);
            out.axis = out.axis / out.axis.norm();
            if (in.n_args < 0 || in.n_args > 6)
                return fail(err, TLBF_EINVAL, "body '%s': function joint axis %d has %d arguments",
                            bn, a, in.n_args);
            if (!is_constant(in.function) && in.function->n_args != in.n_args)
                return fail(err, TLBF_EINVAL,
                            "body '%s': function joint axis %d lists %d coordinates but its "
                            "function takes %d", bn, a, in.n_args, in.function->n_args);
            for (int k = 0; k < in.n_args; ++k) {
                if (in.args[k] < 0 || in.args[k] >= n)
                    return fail(err, TLBF_EINVAL,
                                "body '%s': function joint axis %d argument %d is mobility %d "
                                "(0..%d)", bn, a, k, in.args[k], n - 1);
                for (int l = 0; l < k; ++l)
                    if (in.args[l] == in.args[k])
                        return fail(err, TLBF_EINVAL,
                                    "body '%s': function joint axis %d lists mobility %d twice",
                                    bn, a, in.args[k]);
                out.args[k] = in.args[k];
                if (!is_constant(in.function))
                    used[in.args[k]] = 1;
            }
            out.n_args = in.n_args;
            char what[128];
            std::snprintf(what, sizeof what, "body '%s': function joint axis %d", bn, a);
            if ((rc = copy_function(in.function, out.fn, what, err)))
                return rc;
        }
        for (int k = 0; k < n; ++k)
            if (!used[k])
                return fail(err, TLBF_EINVAL,
                            "body '%s': function joint mobility %d drives no axis (its mass "
                            "matrix row would be zero)", bn, k);
        if (!complete_axes(r.axes, r.name, "rotation", err) ||
            !complete_axes(r.axes + 3, r.name, "translation", err))
            return err ? err->code : TLBF_EINVAL;
    }
    r.nq = joint_dofs(*joint);
    r.first_q = b->nq;
    b->nq += r.nq;
    b->bodies.push_back(std::move(r));
    if (body_index)
        *body_index = index;
    if (first_q)
        *first_q = b->bodies.back().first_q;
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_add_body")
}

extern "C" int tlbf_sb_add_coupling(tlbf_sb_builder *b, int dependent_q, int n_independent,
                                    const int *independent_q, const tlbf_function *f,
                                    tlbf_error *err)
{
    TLBF_SB_TRY
    if (!b || !f || (n_independent > 0 && !independent_q))
        return fail(err, TLBF_EINVAL, "tlbf_sb_add_coupling: NULL argument");
    const int row = (int)b->couplings.size();
    if (dependent_q < 0 || dependent_q >= b->nq)
        return fail(err, TLBF_EINVAL,
                    "coupling %d: dependent coordinate %d out of range (0..%d; add the bodies "
                    "first)", row, dependent_q, b->nq - 1);
    if (n_independent < 0 || n_independent > 6)
        return fail(err, TLBF_EINVAL, "coupling %d: %d independent coordinates (0..6)", row,
                    n_independent);
    if (!is_constant(f) && f->n_args != n_independent)
        return fail(err, TLBF_EINVAL,
                    "coupling %d: %d independent coordinates but the function takes %d", row,
                    n_independent, f->n_args);
    CouplingRec c;
    c.dep = dependent_q;
    for (int k = 0; k < n_independent; ++k) {
        const int q = independent_q[k];
        if (q < 0 || q >= b->nq)
            return fail(err, TLBF_EINVAL, "coupling %d: independent coordinate %d out of range "
                        "(0..%d)", row, q, b->nq - 1);
        if (q == dependent_q)
            return fail(err, TLBF_EINVAL, "coupling %d: coordinate %d is both dependent and "
                        "independent", row, q);
        if (std::find(c.indep.begin(), c.indep.end(), q) != c.indep.end())
            return fail(err, TLBF_EINVAL, "coupling %d: independent coordinate %d listed twice",
                        row, q);
        c.indep.push_back(q);
    }
    for (size_t k = 0; k < b->couplings.size(); ++k)
        if (b->couplings[k].dep == dependent_q)
            return fail(err, TLBF_ERANK,
                        "coupling %d: coordinate %d is already the dependent of coupling %zu "
                        "(the rows of Phi would be redundant)", row, dependent_q, k);
    char what[64];
    std::snprintf(what, sizeof what, "coupling %d", row);
    int rc = copy_function(f, c.fn, what, err);
    if (rc)
        return rc;
    b->couplings.push_back(std::move(c));
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_add_coupling")
}

namespace {
int build_model(tlbf_sb_builder *b, tlbf_sb_model *m, tlbf_error *err)
{
    {
        std::vector<double> mass;
        std::vector<Vec3> com;
        for (const BodyRec &r : b->bodies) {
            mass.push_back(r.mass);
            com.push_back(r.com);
        }
        BridgeForces *g = new BridgeForces(b->gravity, std::move(mass), std::move(com));
        m->forces.adoptSubsystemGuts(g);
        m->sys.addForceSubsystem(m->forces);
        m->fg = g;
    }
    m->names.push_back("ground");
    m->first_q.push_back(0);
    m->body_nq.push_back(0);
    std::vector<MobilizedBody> mob;
    std::vector<FunctionJoint *> fjoints;
    mob.push_back(m->matter.Ground());
    std::vector<int> qbody(b->nq), qoff(b->nq);
    for (size_t i = 1; i < b->bodies.size(); ++i) {
        const BodyRec &r = b->bodies[i];
        const Inertia Icom(Vec3(r.inertia[0], r.inertia[1], r.inertia[2]),
                           Vec3(r.inertia[3], r.inertia[4], r.inertia[5]));
        /* MassProperties wants the inertia about the body origin. */
        const Inertia Io = Icom.shiftFromMassCenter(r.com, r.mass);
        Body::Rigid body(MassProperties(r.mass, r.com, Io));
        MobilizedBody &P = mob[(size_t)r.parent];
        switch (r.type) {
        case TLBF_SB_WELD: mob.push_back(MobilizedBody::Weld(P, r.X_PF, body, r.X_BM)); break;
        case TLBF_SB_PIN: mob.push_back(MobilizedBody::Pin(P, r.X_PF, body, r.X_BM)); break;
        case TLBF_SB_UNIVERSAL:
            mob.push_back(MobilizedBody::Universal(P, r.X_PF, body, r.X_BM));
            break;
        case TLBF_SB_GIMBAL: mob.push_back(MobilizedBody::Gimbal(P, r.X_PF, body, r.X_BM)); break;
        case TLBF_SB_BALL: mob.push_back(MobilizedBody::Ball(P, r.X_PF, body, r.X_BM)); break;
        case TLBF_SB_FREE: mob.push_back(MobilizedBody::Free(P, r.X_PF, body, r.X_BM)); break;
        case TLBF_SB_FUNCTION: {
            if (b->simbody_function_based) {
                /* FunctionBased asserts (aborts) on colinear axes */
                for (int base = 0; base < 6; base += 3)
                    for (int i = 0; i < 3; ++i)
                        for (int k = i + 1; k < 3; ++k)
                            if ((r.axes[base + i].axis % r.axes[base + k].axis).norm() <= 1e-5)
                                return fail(err, TLBF_EUNSUPPORTED,
                                            "body '%s': Simbody's FunctionBased needs pairwise "
                                            "independent axes (%d and %d are colinear)",
                                            r.name.c_str(), base + i, base + k);
                Array_<const SimTK::Function *> fns;
                Array_<Array_<int>> idx;
                Array_<Vec3> axes;
                for (int a = 0; a < 6; ++a) {
                    const AxisRec &ax = r.axes[a];
                    Array_<int> args;
                    if (ax.fn) {
                        for (int k = 0; k < ax.n_args; ++k)
                            args.push_back(ax.args[k]);
                        fns.push_back(new TlbfFunction(ax.fn, ax.n_args));
                    } else {
                        fns.push_back(new SimTK::Function::Constant(0, 0));
                    }
                    idx.push_back(args);
                    axes.push_back(ax.axis);
                }
                mob.push_back(MobilizedBody::FunctionBased(P, r.X_PF, body, r.X_BM, r.nmob, fns,
                                                           idx, axes));
                break;
            }
            FunctionJoint::Axis axes[6];
            for (int a = 0; a < 6; ++a) {
                axes[a].dir = r.axes[a].axis;
                axes[a].fn = r.axes[a].fn;
                axes[a].n_args = r.axes[a].n_args;
                for (int k = 0; k < 6; ++k)
                    axes[a].args[k] = r.axes[a].args[k];
            }
            FunctionJoint *impl = new FunctionJoint(m->matter, r.nmob, axes);
            fjoints.push_back(impl);
            mob.push_back(MobilizedBody::Custom(P, impl, r.X_PF, body, r.X_BM));
            impl->setMobilizedBody(mob.back().getMobilizedBodyIndex());
            break;
        }
        }
        if ((int)mob.back().getMobilizedBodyIndex() != (int)i)
            return fail(err, TLBF_ESIMBODY, "body '%s': Simbody numbered it %d instead of %zu",
                        r.name.c_str(), (int)mob.back().getMobilizedBodyIndex(), i);
        for (int k = 0; k < r.nq; ++k) {
            qbody[(size_t)(r.first_q + k)] = (int)i;
            qoff[(size_t)(r.first_q + k)] = k;
        }
        m->names.push_back(r.name);
        m->first_q.push_back(r.first_q);
        m->body_nq.push_back(r.nq);
    }
    m->analytic_phi = true;
    for (const CouplingRec &c : b->couplings) {
        m->dep_q.push_back(c.dep);
        auto qdot_is_u = [&](int q) {
            const int t = b->bodies[(size_t)qbody[(size_t)q]].type;
            return t != TLBF_SB_BALL && t != TLBF_SB_FREE;
        };
        m->dep_qdot_is_u.push_back(qdot_is_u(c.dep));
        if (!qdot_is_u(c.dep))
            m->analytic_phi = false;
        for (int q : c.indep)
            if (!qdot_is_u(q))
                m->analytic_phi = false;
    }
    m->coup = b->couplings;
    CouplingConstraint *cimpl = nullptr;
    ConstraintIndex coupling;
    if (!b->couplings.empty()) {
        cimpl = new CouplingConstraint(m->matter, b->couplings, qbody, qoff);
        coupling = Constraint::Custom(cimpl).getConstraintIndex();
    }

    State s = m->sys.realizeTopology();
    m->matter.setUseEulerAngles(s, true);
    m->sys.realizeModel(s);
    /* With Euler angles Simbody keeps the quaternion-sized q allocation and
     * leaves the last slot of each ball (free) mobilizer unused, so the
     * bridge's compact q (nq == nu) maps onto Simbody's q through qmap. */
    m->nq = b->nq;
    m->nu = s.getNU();
    m->nb = m->matter.getNumBodies();
    if (m->nu != b->nq)
        return fail(err, TLBF_ESIMBODY, "build: Simbody has nu %d; expected %d", m->nu, b->nq);
    m->qmap.assign((size_t)m->nq, 0);
    m->qmap_identity = true;
    for (int i = 1; i < m->nb; ++i) {
        const MobilizedBody &mb = m->matter.getMobilizedBody(MobilizedBodyIndex(i));
        const int nqi = m->body_nq[(size_t)i];
        if (nqi == 0)
            continue;
        if ((int)mb.getFirstUIndex(s) != m->first_q[(size_t)i] || mb.getNumQ(s) != nqi ||
            mb.getNumU(s) != nqi)
            return fail(err, TLBF_ESIMBODY,
                        "body '%s': Simbody's first u is %d (nq %d, nu %d); the builder returned "
                        "first q %d with %d coordinates", m->names[(size_t)i].c_str(),
                        (int)mb.getFirstUIndex(s), mb.getNumQ(s), mb.getNumU(s),
                        m->first_q[(size_t)i], nqi);
        for (int k = 0; k < nqi; ++k) {
            const int sq = (int)mb.getFirstQIndex(s) + k;
            m->qmap[(size_t)(m->first_q[(size_t)i] + k)] = sq;
            if (sq != m->first_q[(size_t)i] + k)
                m->qmap_identity = false;
        }
    }
    m->sys.realize(s, Stage::Instance);
    if (cimpl)
        cimpl->setIndices(m->matter.getConstraint(coupling), s);
    for (FunctionJoint *fj : fjoints)
        fj->setIndices(s);
    m->nc = s.getNQErr();
    if (m->nc != (int)b->couplings.size() || s.getNUErr() != m->nc)
        return fail(err, TLBF_ESIMBODY, "build: %d constraint rows for %zu couplings", m->nc,
                    b->couplings.size());
    m->defaultState = s;
    return TLBF_OK;
}
} // namespace

extern "C" int tlbf_sb_build(tlbf_sb_builder *b, tlbf_sb_model **m, tlbf_error *err)
{
    std::unique_ptr<tlbf_sb_builder> owned(b);
    TLBF_SB_TRY
    if (!m)
        return fail(err, TLBF_EINVAL, "tlbf_sb_build: NULL output");
    *m = nullptr;
    if (!b)
        return fail(err, TLBF_EINVAL, "tlbf_sb_build: NULL builder");
    std::unique_ptr<tlbf_sb_model> nm(new tlbf_sb_model());
    int rc = build_model(b, nm.get(), err);
    if (rc)
        return rc;
    *m = nm.release();
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_build")
}

extern "C" void tlbf_sb_model_free(tlbf_sb_model *m)
{
    try {
        delete m;
    } catch (...) {
    }
}

extern "C" int tlbf_sb_nq(const tlbf_sb_model *m) { return m ? m->nq : 0; }
extern "C" int tlbf_sb_nu(const tlbf_sb_model *m) { return m ? m->nu : 0; }
extern "C" int tlbf_sb_nconstraints(const tlbf_sb_model *m) { return m ? m->nc : 0; }
extern "C" int tlbf_sb_nbodies(const tlbf_sb_model *m) { return m ? m->nb : 0; }
extern "C" const char *tlbf_sb_body_name(const tlbf_sb_model *m, int body)
{
    if (!m || body < 0 || body >= m->nb)
        return nullptr;
    return m->names[(size_t)body].c_str();
}

extern "C" int tlbf_sb_body_coordinates(const tlbf_sb_model *m, int body, int *first_q, int *nq)
{
    if (!m || body < 0 || body >= m->nb)
        return TLBF_EINVAL;
    if (first_q)
        *first_q = m->first_q[(size_t)body];
    if (nq)
        *nq = m->body_nq[(size_t)body];
    return TLBF_OK;
}

/* ============================================================== states */

namespace {
void init_state(const tlbf_sb_model *m, tlbf_sb_state *s)
{
    s->cur = &s->own;
    s->mat.resize(std::max(m->nu, 6), std::max(m->nu, 6));
    s->vec.resize(m->nu);
    s->vec2.resize(m->nu);
    s->vec3.resize(std::max(m->nu, m->nc));
    s->bodyF.resize(m->nb);
    s->qvec.resize(m->defaultState.getNQ());
}
} // namespace

extern "C" int tlbf_sb_state_create(const tlbf_sb_model *m, tlbf_sb_state **s, tlbf_error *err)
{
    TLBF_SB_TRY
    if (!m || !s)
        return fail(err, TLBF_EINVAL, "tlbf_sb_state_create: NULL argument");
    *s = nullptr;
    std::unique_ptr<tlbf_sb_state> ns(new tlbf_sb_state());
    ns->own = m->defaultState;
    init_state(m, ns.get());
    m->sys.realize(ns->own, Stage::Instance);
    *s = ns.release();
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_state_create")
}

extern "C" int tlbf_sb_state_copy(const tlbf_sb_model *m, const tlbf_sb_state *src,
                                  tlbf_sb_state **dst, tlbf_error *err)
{
    TLBF_SB_TRY
    if (!m || !src || !dst || !src->cur)
        return fail(err, TLBF_EINVAL, "tlbf_sb_state_copy: NULL argument");
    *dst = nullptr;
    std::unique_ptr<tlbf_sb_state> ns(new tlbf_sb_state());
    ns->own = src->st();
    ns->applied_set = src->view ? false : src->applied_set;
    init_state(m, ns.get());
    *dst = ns.release();
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_state_copy")
}

extern "C" void tlbf_sb_state_free(tlbf_sb_state *s)
{
    try {
        delete s;
    } catch (...) {
    }
}

extern "C" int tlbf_sb_set_q(const tlbf_sb_model *m, tlbf_sb_state *s, const double *q,
                             tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_writable(m, s, "tlbf_sb_set_q", err);
    if (rc || (rc = check_input(q, m->nq, "q", "tlbf_sb_set_q", err)))
        return rc;
    Vector &Q = s->own.updQ();
    for (int i = 0; i < m->nq; ++i)
        Q[m->qmap[(size_t)i]] = q[i];
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_set_q")
}

extern "C" int tlbf_sb_set_u(const tlbf_sb_model *m, tlbf_sb_state *s, const double *u,
                             tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_writable(m, s, "tlbf_sb_set_u", err);
    if (rc || (rc = check_input(u, m->nu, "u", "tlbf_sb_set_u", err)))
        return rc;
    Vector &U = s->own.updU();
    for (int i = 0; i < m->nu; ++i)
        U[i] = u[i];
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_set_u")
}

extern "C" int tlbf_sb_set_time(const tlbf_sb_model *m, tlbf_sb_state *s, double t,
                                tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_writable(m, s, "tlbf_sb_set_time", err);
    if (rc)
        return rc;
    if (!std::isfinite(t))
        return fail(err, TLBF_ENUMERIC, "tlbf_sb_set_time: t is %g (not finite)", t);
    s->own.updTime() = t;
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_set_time")
}

extern "C" void tlbf_sb_get_q(const tlbf_sb_model *m, const tlbf_sb_state *s, double *q)
{
    if (!m || !s || !s->cur || !q)
        return;
    try {
        const Vector &Q = s->st().getQ();
        for (int i = 0; i < m->nq; ++i)
            q[i] = Q[m->qmap[(size_t)i]];
    } catch (...) { /* cannot happen for a valid state; never let C see it */
    }
}

extern "C" void tlbf_sb_get_u(const tlbf_sb_model *m, const tlbf_sb_state *s, double *u)
{
    if (!m || !s || !s->cur || !u)
        return;
    try {
        copy_out(s->st().getU(), m->nu, u);
    } catch (...) {
    }
}

extern "C" double tlbf_sb_get_time(const tlbf_sb_model *m, const tlbf_sb_state *s)
{
    if (!m || !s || !s->cur)
        return NAN;
    return s->st().getTime();
}

/* ===================================================== dynamics queries */

extern "C" int tlbf_sb_mass_matrix(const tlbf_sb_model *m, tlbf_sb_state *s, double *M,
                                   tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_query(m, s, M, "tlbf_sb_mass_matrix", err);
    if (rc)
        return rc;
    realize(m, s, Stage::Position);
    m->matter.calcM(s->st(), s->mat);
    copy_out(s->mat, M);
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_mass_matrix")
}

extern "C" int tlbf_sb_coriolis(const tlbf_sb_model *m, tlbf_sb_state *s, double *b,
                                tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_query(m, s, b, "tlbf_sb_coriolis", err);
    if (rc)
        return rc;
    realize(m, s, Stage::Velocity);
    m->matter.calcResidualForceIgnoringConstraints(s->st(), Vector(), Vector_<SpatialVec>(),
                                                   Vector(), s->vec);
    copy_out(s->vec, m->nu, b);
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_coriolis")
}

extern "C" int tlbf_sb_gravity(const tlbf_sb_model *m, tlbf_sb_state *s, double *g,
                               tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_query(m, s, g, "tlbf_sb_gravity", err);
    if (rc)
        return rc;
    realize(m, s, Stage::Position);
    m->fg->gravityForces(s->st(), s->bodyF);
    m->matter.multiplyBySystemJacobianTranspose(s->st(), s->bodyF, s->vec);
    for (int i = 0; i < m->nu; ++i)
        g[i] = -s->vec[i];
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_gravity")
}

extern "C" int tlbf_sb_constraint_errors(const tlbf_sb_model *m, tlbf_sb_state *s, double *phi,
                                         tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_model_state(m, s, "tlbf_sb_constraint_errors", err);
    if (rc)
        return rc;
    if (m->nc && !phi)
        return fail(err, TLBF_EINVAL, "tlbf_sb_constraint_errors: NULL output");
    realize(m, s, Stage::Position);
    copy_out(s->st().getQErr(), m->nc, phi);
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_constraint_errors")
}

extern "C" int tlbf_sb_constraint_jacobian(const tlbf_sb_model *m, tlbf_sb_state *s, double *Phi,
                                           tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_model_state(m, s, "tlbf_sb_constraint_jacobian", err);
    if (rc)
        return rc;
    if (m->nc == 0)
        return TLBF_OK;
    if (!Phi)
        return fail(err, TLBF_EINVAL, "tlbf_sb_constraint_jacobian: NULL output");
    if (m->analytic_phi) {
        /* phi_r = q_d - f_r(q_ind) and u == qdot on every coupled
         * coordinate, so Phi = d phi/dq: a unit entry and -grad f per row
         * (equal to Simbody's calcG, which costs O(nc nu) operator calls:
         * 13 us of the 19 us of the query on the 13-coordinate chain). */
        const Vector &Q = s->st().getQ();
        std::fill(Phi, Phi + (size_t)m->nc * (size_t)m->nu, 0.0);
        double x[6];
        for (int r = 0; r < m->nc; ++r) {
            const CouplingRec &c = m->coup[(size_t)r];
            const int n = (int)c.indep.size();
            for (int k = 0; k < n; ++k)
                x[k] = Q[m->qmap[(size_t)c.indep[(size_t)k]]];
            Phi[r + (size_t)m->nc * (size_t)c.dep] += 1.0;
            for (int k = 0; k < n; ++k)
                Phi[r + (size_t)m->nc * (size_t)c.indep[(size_t)k]] -=
                    tlbf_function_derivative(c.fn.get(), x, 1, &k);
        }
        return TLBF_OK;
    }
    realize(m, s, Stage::Velocity);
    m->matter.calcG(s->st(), s->mat);
    copy_out(s->mat, Phi);
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_constraint_jacobian")
}

extern "C" int tlbf_sb_constraint_bias(const tlbf_sb_model *m, tlbf_sb_state *s,
                                       double *Phidot_u, tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_model_state(m, s, "tlbf_sb_constraint_bias", err);
    if (rc)
        return rc;
    if (m->nc == 0)
        return TLBF_OK;
    if (!Phidot_u)
        return fail(err, TLBF_EINVAL, "tlbf_sb_constraint_bias: NULL output");
    realize(m, s, Stage::Velocity);
    /* Simbody: paerr = G udot + bias, i.e. bias = Phidot u. */
    m->matter.calcBiasForAccelerationConstraints(s->st(), s->vec3);
    copy_out(s->vec3, m->nc, Phidot_u);
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_constraint_bias")
}

extern "C" int tlbf_sb_forward_dynamics(const tlbf_sb_model *m, tlbf_sb_state *s,
                                        const double *tau, double *udot, double *lambda,
                                        tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_writable(m, s, "tlbf_sb_forward_dynamics", err);
    if (rc)
        return rc;
    if (tau) {
        for (int i = 0; i < m->nu; ++i) {
            if (!std::isfinite(tau[i]))
                return fail(err, TLBF_ENUMERIC, "tlbf_sb_forward_dynamics: tau[%d] is %g", i,
                            tau[i]);
            s->vec[i] = tau[i];
        }
        m->fg->setApplied(s->own, tau, m->nu);
        s->applied_set = true;
    } else if (s->applied_set) {
        m->fg->setApplied(s->own, nullptr, m->nu);
        s->applied_set = false;
    }
    m->sys.realize(s->own, Stage::Acceleration);
    const Vector &ud = s->own.getUDot();
    for (int i = 0; i < m->nu; ++i)
        if (!std::isfinite(ud[i]))
            return fail(err, TLBF_ENUMERIC,
                        "tlbf_sb_forward_dynamics: udot[%d] is %g (singular mass matrix: a "
                        "massless body on a moving joint?)", i, ud[i]);
    if (udot)
        copy_out(ud, m->nu, udot);
    if (lambda && m->nc) {
        const Vector &L = m->matter.getConstraintMultipliers(s->own);
        for (int i = 0; i < m->nc; ++i)
            lambda[i] = -L[i]; /* Phi^T lambda = -G^T lambda_simbody */
    }
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_forward_dynamics")
}

extern "C" int tlbf_sb_inverse_dynamics(const tlbf_sb_model *m, tlbf_sb_state *s,
                                        const double *udot, double *tau, tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_model_state(m, s, "tlbf_sb_inverse_dynamics", err);
    if (rc)
        return rc;
    if (!udot || !tau)
        return fail(err, TLBF_EINVAL, "tlbf_sb_inverse_dynamics: NULL argument");
    for (int i = 0; i < m->nu; ++i) {
        if (!std::isfinite(udot[i]))
            return fail(err, TLBF_ENUMERIC, "tlbf_sb_inverse_dynamics: udot[%d] is %g", i,
                        udot[i]);
        s->vec2[i] = udot[i];
    }
    realize(m, s, Stage::Velocity);
    /* residual = M udot + b - J^T F_gravity = M udot + b + g */
    m->fg->gravityForces(s->st(), s->bodyF);
    m->matter.calcResidualForceIgnoringConstraints(s->st(), Vector(), s->bodyF, s->vec2, s->vec);
    copy_out(s->vec, m->nu, tau);
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_inverse_dynamics")
}

namespace {
int station_args(const tlbf_sb_model *m, tlbf_sb_state *s, int body, const double *station,
                 const char *where, tlbf_error *err)
{
    int rc = check_model_state(m, s, where, err);
    if (rc || (rc = check_body(m, body, where, err)))
        return rc;
    if (!station)
        return fail(err, TLBF_EINVAL, "%s: NULL station", where);
    if (!finite3(station))
        return fail(err, TLBF_ENUMERIC, "%s: station (%g, %g, %g) on body '%s' is not finite",
                    where, station[0], station[1], station[2], m->names[(size_t)body].c_str());
    return TLBF_OK;
}
} // namespace

extern "C" int tlbf_sb_qdot(const tlbf_sb_model *m, tlbf_sb_state *s, const double *u,
                            double *qdot, tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_query(m, s, qdot, "tlbf_sb_qdot", err);
    if (rc)
        return rc;
    realize(m, s, Stage::Position);
    if (u) {
        for (int i = 0; i < m->nu; ++i) {
            if (!std::isfinite(u[i]))
                return fail(err, TLBF_ENUMERIC, "tlbf_sb_qdot: u[%d] is %g", i, u[i]);
            s->vec2[i] = u[i];
        }
    } else {
        s->vec2 = s->st().getU();
    }
    m->matter.multiplyByN(s->st(), false, s->vec2, s->qvec);
    for (int i = 0; i < m->nq; ++i)
        qdot[i] = s->qvec[m->qmap[(size_t)i]];
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_qdot")
}

extern "C" int tlbf_sb_station_jacobian(const tlbf_sb_model *m, tlbf_sb_state *s, int body,
                                        const double station[3], double *J, double *Jdot_u,
                                        tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = station_args(m, s, body, station, "tlbf_sb_station_jacobian", err);
    if (rc)
        return rc;
    const Vec3 p(station[0], station[1], station[2]);
    const MobilizedBodyIndex mb(body);
    if (J) {
        realize(m, s, Stage::Position);
        m->matter.calcStationJacobian(s->st(), mb, p, s->mat);
        copy_out(s->mat, J);
    }
    if (Jdot_u) {
        realize(m, s, Stage::Velocity);
        const Vec3 a = m->matter.calcBiasForStationJacobian(s->st(), mb, p);
        for (int i = 0; i < 3; ++i)
            Jdot_u[i] = a[i];
    }
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_station_jacobian")
}

extern "C" int tlbf_sb_frame_jacobian(const tlbf_sb_model *m, tlbf_sb_state *s, int body,
                                      const double station[3], double *J, double *Jdot_u,
                                      tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = station_args(m, s, body, station, "tlbf_sb_frame_jacobian", err);
    if (rc)
        return rc;
    const Vec3 p(station[0], station[1], station[2]);
    const MobilizedBodyIndex mb(body);
    if (J) {
        realize(m, s, Stage::Position);
        m->matter.calcFrameJacobian(s->st(), mb, p, s->mat);
        copy_out(s->mat, J);
    }
    if (Jdot_u) {
        realize(m, s, Stage::Velocity);
        const SpatialVec a = m->matter.calcBiasForFrameJacobian(s->st(), mb, p);
        for (int i = 0; i < 3; ++i) {
            Jdot_u[i] = a[0][i];
            Jdot_u[3 + i] = a[1][i];
        }
    }
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_frame_jacobian")
}

extern "C" int tlbf_sb_body_pose(const tlbf_sb_model *m, tlbf_sb_state *s, int body,
                                 tlbf_sb_transform *X_GB, tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_model_state(m, s, "tlbf_sb_body_pose", err);
    if (rc || (rc = check_body(m, body, "tlbf_sb_body_pose", err)))
        return rc;
    if (!X_GB)
        return fail(err, TLBF_EINVAL, "tlbf_sb_body_pose: NULL output");
    realize(m, s, Stage::Position);
    const Transform &X =
        m->matter.getMobilizedBody(MobilizedBodyIndex(body)).getBodyTransform(s->st());
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j)
            X_GB->R[i + 3 * j] = X.R()[i][j];
        X_GB->p[i] = X.p()[i];
    }
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_body_pose")
}

extern "C" int tlbf_sb_station_position(const tlbf_sb_model *m, tlbf_sb_state *s, int body,
                                        const double station[3], double p[3], tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = station_args(m, s, body, station, "tlbf_sb_station_position", err);
    if (rc)
        return rc;
    if (!p)
        return fail(err, TLBF_EINVAL, "tlbf_sb_station_position: NULL output");
    realize(m, s, Stage::Position);
    const Vec3 r = m->matter.getMobilizedBody(MobilizedBodyIndex(body))
                       .findStationLocationInGround(s->st(), Vec3(station[0], station[1], station[2]));
    for (int i = 0; i < 3; ++i)
        p[i] = r[i];
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_station_position")
}

extern "C" int tlbf_sb_station_velocity(const tlbf_sb_model *m, tlbf_sb_state *s, int body,
                                        const double station[3], double v[3], tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = station_args(m, s, body, station, "tlbf_sb_station_velocity", err);
    if (rc)
        return rc;
    if (!v)
        return fail(err, TLBF_EINVAL, "tlbf_sb_station_velocity: NULL output");
    realize(m, s, Stage::Velocity);
    const Vec3 r = m->matter.getMobilizedBody(MobilizedBodyIndex(body))
                       .findStationVelocityInGround(s->st(), Vec3(station[0], station[1], station[2]));
    for (int i = 0; i < 3; ++i)
        v[i] = r[i];
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_station_velocity")
}

extern "C" int tlbf_sb_energy(const tlbf_sb_model *m, tlbf_sb_state *s, double *kinetic,
                              double *potential, tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_model_state(m, s, "tlbf_sb_energy", err);
    if (rc)
        return rc;
    if (kinetic) {
        realize(m, s, Stage::Velocity);
        *kinetic = m->matter.calcKineticEnergy(s->st());
    }
    if (potential) {
        realize(m, s, Stage::Position);
        *potential = m->fg->potential(s->st());
    }
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_energy")
}

extern "C" int tlbf_sb_realize_acceleration(const tlbf_sb_model *m, tlbf_sb_state *s,
                                            tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_writable(m, s, "tlbf_sb_realize_acceleration", err);
    if (rc)
        return rc;
    if (s->applied_set) {
        m->fg->setApplied(s->own, nullptr, m->nu);
        s->applied_set = false;
    }
    m->sys.realize(s->own, Stage::Acceleration);
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_realize_acceleration")
}

extern "C" int tlbf_sb_project_couplings(const tlbf_sb_model *m, tlbf_sb_state *s,
                                         tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_writable(m, s, "tlbf_sb_project_couplings", err);
    if (rc)
        return rc;
    if (m->nc == 0)
        return TLBF_OK;
    for (int r = 0; r < m->nc; ++r)
        if (!m->dep_qdot_is_u[(size_t)r])
            return fail(err, TLBF_EUNSUPPORTED,
                        "tlbf_sb_project_couplings: coupling %d's dependent coordinate %d is a "
                        "ball/free joint angle (its u is not its qdot)", r, m->dep_q[(size_t)r]);
    /* Fixed-point (Jacobi) sweeps on the dependent coordinates only:
     * phi_r = q_dep(r) - f_r(q_indep) has unit derivative in q_dep(r), so
     * q_dep -= phi is exact for rows whose independents are not dependents,
     * and converges in (chain depth) sweeps otherwise. Unlike
     * System::project, the independent coordinates never move. */
    Vector e((int)m->nc);
    for (int level = 0; level < 2; ++level) {
        const Stage stage = level == 0 ? Stage::Position : Stage::Velocity;
        int sweep = 0;
        for (; sweep < 100; ++sweep) {
            m->sys.realize(s->own, stage);
            e = level == 0 ? s->own.getQErr() : s->own.getUErr();
            double worst = 0;
            for (int i = 0; i < m->nc; ++i)
                worst = std::max(worst, std::fabs(e[i]));
            if (!std::isfinite(worst))
                return fail(err, TLBF_ENUMERIC, "tlbf_sb_project_couplings: non-finite error");
            if (worst <= 1e-15)
                break;
            Vector &x = level == 0 ? s->own.updQ() : s->own.updU();
            for (int r = 0; r < m->nc; ++r) {
                const int d = m->dep_q[(size_t)r];
                x[level == 0 ? m->qmap[(size_t)d] : d] -= e[r];
            }
        }
        if (sweep == 100)
            return fail(err, TLBF_EMAXITER,
                        "tlbf_sb_project_couplings: %s errors did not converge (cyclic "
                        "couplings?)", level == 0 ? "position" : "velocity");
    }
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_project_couplings")
}

/* ========================================================= integration */

struct tlbf_sb_integrator {
    const tlbf_sb_model *m = nullptr;
    tlbf_sb_state *s = nullptr;
    std::unique_ptr<RungeKuttaMersonIntegrator> integ;
    IntegContext ctx;
    bool failed = false;
};

namespace {
/* Sets the thread's current integrator for the duration of a scope. */
struct ScopedIntegrator {
    IntegContext *prev;
    explicit ScopedIntegrator(IntegContext *c) : prev(tls_integ) { tls_integ = c; }
    ~ScopedIntegrator() { tls_integ = prev; }
};
} // namespace

extern "C" int tlbf_sb_integrator_create(const tlbf_sb_model *m, tlbf_sb_state *s,
                                         const tlbf_sb_integrator_options *opt,
                                         tlbf_sb_force_fn force, void *user,
                                         tlbf_sb_integrator **it, tlbf_error *err)
{
    TLBF_SB_TRY
    if (!it)
        return fail(err, TLBF_EINVAL, "tlbf_sb_integrator_create: NULL output");
    *it = nullptr;
    int rc = check_writable(m, s, "tlbf_sb_integrator_create", err);
    if (rc)
        return rc;
    const double acc = opt && opt->accuracy > 0 ? opt->accuracy : 1e-6;
    const double ctol = opt && opt->constraint_tolerance > 0 ? opt->constraint_tolerance : acc;
    const double hmax = opt ? opt->max_step : 0;
    if (!std::isfinite(acc) || !std::isfinite(ctol) || !std::isfinite(hmax) || hmax < 0 ||
        acc >= 1)
        return fail(err, TLBF_EINVAL,
                    "tlbf_sb_integrator_create: bad options (accuracy %g, constraint tolerance "
                    "%g, max step %g)", acc, ctol, hmax);
    std::unique_ptr<tlbf_sb_integrator> ni(new tlbf_sb_integrator());
    ni->m = m;
    ni->s = s;
    ni->ctx.fn = force;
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
    if (hmax > 0)
        ni->integ->setMaximumStepSize(hmax);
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
    try {
        ScopedIntegrator scope(&ni->ctx);
        ni->integ->initialize(start);
    } catch (...) {
        /* Simbody may wrap the callback's stop in its own exception */
        if (!ni->ctx.rc)
            throw;
    }
    if (ni->ctx.rc)
        return fail(err, ni->ctx.rc, "tlbf_sb_integrator_create: force callback returned %d",
                    ni->ctx.rc);
    s->own = ni->integ->getState();
    s->applied_set = false;
    *it = ni.release();
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_integrator_create")
}

extern "C" int tlbf_sb_integrator_step_to(tlbf_sb_integrator *it, double t, tlbf_error *err)
{
    if (!it)
        return fail(err, TLBF_EINVAL, "tlbf_sb_integrator_step_to: NULL integrator");
    if (it->failed)
        return fail(err, TLBF_EINVAL,
                    "tlbf_sb_integrator_step_to: the integrator failed earlier; create a new one");
    if (!std::isfinite(t))
        return fail(err, TLBF_EINVAL, "tlbf_sb_integrator_step_to: t is %g", t);
    try {
        ScopedIntegrator scope(&it->ctx);
        Integrator &I = *it->integ;
        if (t < I.getTime())
            return fail(err, TLBF_EINVAL,
                        "tlbf_sb_integrator_step_to: t = %g is before the current time %g", t,
                        I.getTime());
        while (I.getTime() < t) {
            I.stepTo(t);
            if (it->ctx.rc)
                throw CallbackStop{it->ctx.rc};
            if (I.isSimulationOver()) {
                it->failed = true;
                return fail(err, TLBF_EDIVERGED,
                            "tlbf_sb_integrator_step_to: Simbody ended the simulation at t = %g "
                            "(%s)", I.getTime(),
                            Integrator::getTerminationReasonString(I.getTerminationReason())
                                .c_str());
            }
        }
        it->s->own = I.getState();
        it->s->applied_set = false;
        return TLBF_OK;
    } catch (const CallbackStop &stop) {
        it->failed = true;
        return fail(err, stop.code,
                    "tlbf_sb_integrator_step_to: force callback returned %d (%s) at t = %.9g; "
                    "integration stopped", stop.code, tlbf_strerror(stop.code),
                    it->ctx.t_fail);
    } catch (const std::exception &e) {
        it->failed = true;
        if (it->ctx.rc)
            return fail(err, it->ctx.rc,
                        "tlbf_sb_integrator_step_to: force callback returned %d (%s) at "
                        "t = %.9g; integration stopped", it->ctx.rc, tlbf_strerror(it->ctx.rc),
                        it->ctx.t_fail);
        return fail_exception(err, "tlbf_sb_integrator_step_to", e);
    } catch (...) {
        it->failed = true;
        return fail(err, TLBF_ESIMBODY, "tlbf_sb_integrator_step_to: unknown C++ exception");
    }
}

extern "C" void tlbf_sb_integrator_stats(const tlbf_sb_integrator *it, long *steps,
                                         long *evaluations)
{
    if (!it)
        return;
    try {
        if (steps)
            *steps = it->integ->getNumStepsTaken();
        if (evaluations)
            *evaluations = it->integ->getNumRealizations();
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

/* ============================================ C++ access (tlbf_simbody_cxx.hpp) */

#include "tlbf_simbody_cxx.hpp"

namespace tlbf_sb_cxx {
const MultibodySystem &system(const tlbf_sb_model *m) { return m->sys; }
const SimbodyMatterSubsystem &matter(const tlbf_sb_model *m) { return m->matter; }
State &state(tlbf_sb_state *s) { return s->own; }
int q_index(const tlbf_sb_model *m, int q) { return m->qmap[(size_t)q]; }
void gravity_forces(const tlbf_sb_model *m, const State &s, Vector_<SpatialVec> &F)
{
    m->fg->gravityForces(s, F);
}
} // namespace tlbf_sb_cxx
