/* bridge_builder.cpp - building a model: the builder records bodies, joints
 * and couplings as plain data and validates every input first (so that
 * Simbody, whose Debian build has assertions compiled in, never sees input it
 * would abort on); tlbf_sb_build turns the record into a MultibodySystem with
 * the bridge's mobilizer, coupling constraint and force subsystem. Also the
 * model's accessors. */
#include "bridge_internal.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>

using namespace tlbf_bridge;

namespace
{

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
                    "(|R^T R - I| = %.3g, det = %.6g)",
                    body.c_str(), what, worst, det(R));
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
                    "body '%s': negative moment of inertia (Ixx %g, Iyy %g, Izz %g)", body.c_str(),
                    xx, yy, zz);
    if (xx + yy + slop < zz || xx + zz + slop < yy || yy + zz + slop < xx)
        return fail(err, TLBF_ENUMERIC,
                    "body '%s': moments of inertia (%g, %g, %g) violate the triangle "
                    "inequality (no rigid body has them)",
                    body.c_str(), xx, yy, zz);
    if (xx + slop < 2 * std::fabs(yz) || yy + slop < 2 * std::fabs(xz) ||
        zz + slop < 2 * std::fabs(xy))
        return fail(err, TLBF_ENUMERIC,
                    "body '%s': products of inertia (%g, %g, %g) too large for the moments "
                    "(%g, %g, %g)",
                    body.c_str(), xy, xz, yz, xx, yy, zz);
    /* positive semi-definite: all principal minors >= 0 (relative slack) */
    const double m2a = xx * yy - xy * xy, m2b = xx * zz - xz * xz, m2c = yy * zz - yz * yz;
    const double d3 =
        xx * (yy * zz - yz * yz) - xy * (xy * zz - yz * xz) + xz * (xy * yz - yy * xz);
    const double s2 = 1e-9 * scale * scale, s3 = 1e-9 * scale * scale * scale;
    if (m2a < -s2 || m2b < -s2 || m2c < -s2 || d3 < -s3)
        return fail(err, TLBF_ENUMERIC, "body '%s': inertia matrix is not positive semi-definite",
                    body.c_str());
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
    if (rc == TLBF_OK) rc = tlbf_function_prepare(f.get(), &e);
    if (rc != TLBF_OK) {
        tlbf_function_free(f.get());
        return fail(err, rc, "%s: %s", what, e.message);
    }
    out = FnPtr(f.release(), FnDeleter());
    return TLBF_OK;
}

/* A SimTK::Function evaluated by tlbf's own evaluator (core/base/function.c),
 * so that the bridge and the C side compute the same numbers. Used only for
 * the reference FunctionBased mobilizer (bridge_mobilizer.cpp evaluates the
 * functions directly). */
class TlbfFunction : public SimTK::Function
{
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
        if (order < 1) return calcValue(x);
        if (order > 3) return 0.0; /* every tlbf function is at most cubic piecewise */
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
        if (!ax[i].fn || ax[i].fn->type == TLBF_FN_CONSTANT) continue;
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
        if (ax[i].fn) continue;
        /* keep a given unused axis if it is independent, else pick one */
        Vec3 best(0);
        double bestn = 0;
        for (int c = -1; c < 3; ++c) {
            Vec3 v = c < 0 ? ax[i].axis : cand[c];
            if (!(v.norm() > 0)) continue;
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

extern "C" int tlbf_sb_builder_create(const double gravity[3], tlbf_sb_builder **b, tlbf_error *err)
{
    TLBF_SB_TRY
    if (!b) return fail(err, TLBF_EINVAL, "tlbf_sb_builder_create: NULL output");
    *b = nullptr;
    if (gravity && !finite3(gravity))
        return fail(err, TLBF_ENUMERIC,
                    "tlbf_sb_builder_create: gravity (%g, %g, %g) is not finite", gravity[0],
                    gravity[1], gravity[2]);
    std::unique_ptr<tlbf_sb_builder> nb(new tlbf_sb_builder());
    nb->gravity = gravity ? Vec3(gravity[0], gravity[1], gravity[2]) : Vec3(0);
    BodyRec ground{};
    ground.name = "ground";
    nb->bodies.push_back(ground);
    *b = nb.release();
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_builder_create", "creating a builder")
}

extern "C" int tlbf_sb_builder_use_simbody_function_based(tlbf_sb_builder *b, int enable)
{
    if (!b) return TLBF_EINVAL;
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
    if (mass < 0) return fail(err, TLBF_ENUMERIC, "body '%s': negative mass %g", bn, mass);
    if (!finite3(mass_center))
        return fail(err, TLBF_ENUMERIC, "body '%s': mass centre (%g, %g, %g) is not finite", bn,
                    mass_center[0], mass_center[1], mass_center[2]);
    int rc = check_inertia(inertia, r.name, err);
    if (rc) return rc;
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
            return fail(err, TLBF_EINVAL, "body '%s': function joint with %d mobilities (1..6)", bn,
                        n);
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
            if (!in.function) continue;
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
                            "function takes %d",
                            bn, a, in.n_args, in.function->n_args);
            for (int k = 0; k < in.n_args; ++k) {
                if (in.args[k] < 0 || in.args[k] >= n)
                    return fail(err, TLBF_EINVAL,
                                "body '%s': function joint axis %d argument %d is mobility %d "
                                "(0..%d)",
                                bn, a, k, in.args[k], n - 1);
                for (int l = 0; l < k; ++l)
                    if (in.args[l] == in.args[k])
                        return fail(err, TLBF_EINVAL,
                                    "body '%s': function joint axis %d lists mobility %d twice", bn,
                                    a, in.args[k]);
                out.args[k] = in.args[k];
                if (!is_constant(in.function)) used[in.args[k]] = 1;
            }
            out.n_args = in.n_args;
            char what[128];
            std::snprintf(what, sizeof what, "body '%s': function joint axis %d", bn, a);
            if ((rc = copy_function(in.function, out.fn, what, err))) return rc;
        }
        for (int k = 0; k < n; ++k)
            if (!used[k])
                return fail(err, TLBF_EINVAL,
                            "body '%s': function joint mobility %d drives no axis (its mass "
                            "matrix row would be zero)",
                            bn, k);
        if (!complete_axes(r.axes, r.name, "rotation", err) ||
            !complete_axes(r.axes + 3, r.name, "translation", err))
            return err ? err->code : TLBF_EINVAL;
    }
    r.nq = joint_dofs(*joint);
    r.first_q = b->nq;
    b->nq += r.nq;
    b->bodies.push_back(std::move(r));
    if (body_index) *body_index = index;
    if (first_q) *first_q = b->bodies.back().first_q;
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_add_body", "adding body '" + std::string(name ? name : "") + "'")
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
                    "first)",
                    row, dependent_q, b->nq - 1);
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
            return fail(err, TLBF_EINVAL,
                        "coupling %d: independent coordinate %d out of range "
                        "(0..%d)",
                        row, q, b->nq - 1);
        if (q == dependent_q)
            return fail(err, TLBF_EINVAL,
                        "coupling %d: coordinate %d is both dependent and "
                        "independent",
                        row, q);
        if (std::find(c.indep.begin(), c.indep.end(), q) != c.indep.end())
            return fail(err, TLBF_EINVAL, "coupling %d: independent coordinate %d listed twice",
                        row, q);
        c.indep.push_back(q);
    }
    for (size_t k = 0; k < b->couplings.size(); ++k)
        if (b->couplings[k].dep == dependent_q)
            return fail(err, TLBF_ERANK,
                        "coupling %d: coordinate %d is already the dependent of coupling %zu "
                        "(the rows of Phi would be redundant)",
                        row, dependent_q, k);
    char what[64];
    std::snprintf(what, sizeof what, "coupling %d", row);
    int rc = copy_function(f, c.fn, what, err);
    if (rc) return rc;
    b->couplings.push_back(std::move(c));
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_add_coupling",
                  "adding a coupling of coordinate " + std::to_string(dependent_q))
}

namespace
{

/* The bridge's force subsystem, with each body's mass and mass centre. */
void add_forces(const tlbf_sb_builder *b, tlbf_sb_model *m)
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

/* Reference only: Simbody's own FunctionBased mobilizer for a function joint. */
int add_function_based(const BodyRec &r, MobilizedBody &P, const Body::Rigid &body,
                       std::vector<MobilizedBody> &mob, tlbf_error *err)
{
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
    mob.push_back(MobilizedBody::FunctionBased(P, r.X_PF, body, r.X_BM, r.nmob, fns, idx, axes));
    return TLBF_OK;
}

/* Body i of the builder as Simbody's MobilizedBody i on its joint. */
int add_mobilizer(const tlbf_sb_builder *b, tlbf_sb_model *m, size_t i,
                  std::vector<MobilizedBody> &mob, std::vector<FunctionJoint *> &fjoints,
                  tlbf_error *err)
{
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
    case TLBF_SB_UNIVERSAL: mob.push_back(MobilizedBody::Universal(P, r.X_PF, body, r.X_BM)); break;
    case TLBF_SB_GIMBAL: mob.push_back(MobilizedBody::Gimbal(P, r.X_PF, body, r.X_BM)); break;
    case TLBF_SB_BALL: mob.push_back(MobilizedBody::Ball(P, r.X_PF, body, r.X_BM)); break;
    case TLBF_SB_FREE: mob.push_back(MobilizedBody::Free(P, r.X_PF, body, r.X_BM)); break;
    case TLBF_SB_FUNCTION:
        if (b->simbody_function_based) {
            const int rc = add_function_based(r, P, body, mob, err);
            if (rc) return rc;
            break;
        }
        FunctionJoint *impl = new FunctionJoint(m->matter, r.nmob, r.axes);
        fjoints.push_back(impl);
        mob.push_back(MobilizedBody::Custom(P, impl, r.X_PF, body, r.X_BM));
        impl->setMobilizedBody(mob.back().getMobilizedBodyIndex());
        break;
    }
    if ((int)mob.back().getMobilizedBodyIndex() != (int)i)
        return fail(err, TLBF_ESIMBODY, "body '%s': Simbody numbered it %d instead of %zu",
                    r.name.c_str(), (int)mob.back().getMobilizedBodyIndex(), i);
    return TLBF_OK;
}

/* The coupling rows: the model's record of them (analytic Phi, projection)
 * and the one Simbody constraint. */
CouplingConstraint *add_couplings(const tlbf_sb_builder *b, tlbf_sb_model *m,
                                  const std::vector<int> &qbody, const std::vector<int> &qoff,
                                  ConstraintIndex &index)
{
    m->analytic_phi = true;
    auto qdot_is_u = [&](int q) {
        const int t = b->bodies[(size_t)qbody[(size_t)q]].type;
        return t != TLBF_SB_BALL && t != TLBF_SB_FREE;
    };
    for (const CouplingRec &c : b->couplings) {
        m->dep_q.push_back(c.dep);
        m->dep_qdot_is_u.push_back(qdot_is_u(c.dep));
        if (!qdot_is_u(c.dep)) m->analytic_phi = false;
        for (int q : c.indep)
            if (!qdot_is_u(q)) m->analytic_phi = false;
    }
    m->coup = b->couplings;
    if (b->couplings.empty()) return nullptr;
    CouplingConstraint *impl = new CouplingConstraint(m->matter, b->couplings, qbody, qoff);
    index = Constraint::Custom(impl).getConstraintIndex();
    return impl;
}

/* With Euler angles Simbody keeps the quaternion-sized q allocation and
 * leaves the last slot of each ball (free) mobilizer unused, so the bridge's
 * compact q (nq == nu) maps onto Simbody's q through qmap. */
int map_coordinates(const tlbf_sb_builder *b, tlbf_sb_model *m, const State &s, tlbf_error *err)
{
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
        if (nqi == 0) continue;
        if ((int)mb.getFirstUIndex(s) != m->first_q[(size_t)i] || mb.getNumQ(s) != nqi ||
            mb.getNumU(s) != nqi)
            return fail(err, TLBF_ESIMBODY,
                        "body '%s': Simbody's first u is %d (nq %d, nu %d); the builder returned "
                        "first q %d with %d coordinates",
                        m->names[(size_t)i].c_str(), (int)mb.getFirstUIndex(s), mb.getNumQ(s),
                        mb.getNumU(s), m->first_q[(size_t)i], nqi);
        for (int k = 0; k < nqi; ++k) {
            const int sq = (int)mb.getFirstQIndex(s) + k;
            m->qmap[(size_t)(m->first_q[(size_t)i] + k)] = sq;
            if (sq != m->first_q[(size_t)i] + k) m->qmap_identity = false;
        }
    }
    return TLBF_OK;
}

int build_model(tlbf_sb_builder *b, tlbf_sb_model *m, tlbf_error *err)
{
    add_forces(b, m);
    m->names.push_back("ground");
    m->first_q.push_back(0);
    m->body_nq.push_back(0);
    std::vector<MobilizedBody> mob;
    std::vector<FunctionJoint *> fjoints;
    mob.push_back(m->matter.Ground());
    std::vector<int> qbody(b->nq), qoff(b->nq);
    for (size_t i = 1; i < b->bodies.size(); ++i) {
        const BodyRec &r = b->bodies[i];
        int rc;
        try {
            rc = add_mobilizer(b, m, i, mob, fjoints, err);
        } catch (const std::exception &e) {
            return fail_exception(err, "tlbf_sb_build", "adding body '" + r.name + "' on its joint",
                                  e);
        }
        if (rc) return rc;
        for (int k = 0; k < r.nq; ++k) {
            qbody[(size_t)(r.first_q + k)] = (int)i;
            qoff[(size_t)(r.first_q + k)] = k;
        }
        m->names.push_back(r.name);
        m->first_q.push_back(r.first_q);
        m->body_nq.push_back(r.nq);
    }
    ConstraintIndex coupling;
    CouplingConstraint *cimpl = add_couplings(b, m, qbody, qoff, coupling);

    State s = m->sys.realizeTopology();
    m->matter.setUseEulerAngles(s, true);
    m->sys.realizeModel(s);
    int rc = map_coordinates(b, m, s, err);
    if (rc) return rc;
    m->sys.realize(s, Stage::Instance);
    if (cimpl) cimpl->setIndices(m->matter.getConstraint(coupling), s);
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
    TLBF_SB_TRY_QUIET
    if (!m) return fail(err, TLBF_EINVAL, "tlbf_sb_build: NULL output");
    *m = nullptr;
    if (!b) return fail(err, TLBF_EINVAL, "tlbf_sb_build: NULL builder");
    std::unique_ptr<tlbf_sb_model> nm(new tlbf_sb_model());
    int rc = build_model(b, nm.get(), err);
    if (rc) return rc;
    *m = nm.release();
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_build", "building the model")
}

extern "C" void tlbf_sb_model_free(tlbf_sb_model *m)
{
    try {
        delete m;
    } catch (...) {
    }
}

extern "C" int tlbf_sb_nq(const tlbf_sb_model *m)
{
    return m ? m->nq : 0;
}
extern "C" int tlbf_sb_nu(const tlbf_sb_model *m)
{
    return m ? m->nu : 0;
}
extern "C" int tlbf_sb_nconstraints(const tlbf_sb_model *m)
{
    return m ? m->nc : 0;
}
extern "C" int tlbf_sb_nbodies(const tlbf_sb_model *m)
{
    return m ? m->nb : 0;
}
extern "C" const char *tlbf_sb_body_name(const tlbf_sb_model *m, int body)
{
    if (!m || body < 0 || body >= m->nb) return nullptr;
    return m->names[(size_t)body].c_str();
}

extern "C" int tlbf_sb_body_coordinates(const tlbf_sb_model *m, int body, int *first_q, int *nq)
{
    if (!m || body < 0 || body >= m->nb) return TLBF_EINVAL;
    if (first_q) *first_q = m->first_q[(size_t)body];
    if (nq) *nq = m->body_nq[(size_t)body];
    return TLBF_OK;
}
