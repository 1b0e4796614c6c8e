/* bridge_internal.hpp - what the bridge's source files share (private to
 * simbody_bridge/; callers use tlbf_simbody.h, C++ tests tlbf_simbody_cxx.hpp).
 *
 * The handles behind the C API (builder, model, state), the builder's plain
 * records, the three Simbody elements the bridge implements itself (function
 * mobilizer, coupling constraint, force subsystem), the integrator's callback
 * context, and the error, console and argument helpers. Which file defines
 * what, and which calls which: docs/bridge.md, "Source files". */
#ifndef TLBF_BRIDGE_INTERNAL_HPP
#define TLBF_BRIDGE_INTERNAL_HPP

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

#include <exception>
#include <memory>
#include <string>
#include <vector>

namespace tlbf_bridge
{

using namespace SimTK;

/* ================================================== errors (bridge_common.cpp) */

int fail(tlbf_error *err, int code, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* A C++ exception caught at the C boundary, as a message in the user's terms:
 * "<where>: <doing> failed[: <cause>] (Simbody: <first line>)". `doing` says
 * what the bridge was doing, on which body where it knows ("computing the
 * mass matrix", "adding body 'humerus' on its joint"); `cause`, when the
 * caller could find it out, why in the model's terms. Simbody's own text is
 * kept only as the trailing clause, trimmed to its first line.
 * TLBF_ENOMEM for bad_alloc, TLBF_ESIMBODY otherwise. */
int fail_exception(tlbf_error *err, const char *where, const std::string &doing,
                   const std::exception &e, const std::string &cause = std::string());

/* Simbody's text reduced to its first meaningful line (without the
 * "SimTK Exception thrown at file:line:" header), at most `max` characters. */
std::string simbody_first_line(const std::exception &e, size_t max = 160);

/* Thrown from inside the force subsystem to stop an integration when the
 * user's callback fails; caught by the integrator's entry points. */
struct CallbackStop {
    int code;
};

/* Every extern "C" entry point that can throw is wrapped in these. `doing` is
 * an expression (const char * or std::string) evaluated only when something
 * was thrown; the entry point's parameters are in scope there. */
#define TLBF_SB_TRY try {
/* The same, for entry points that call into Simbody: the console is muted
 * for the call (QuietConsole). */
#define TLBF_SB_TRY_QUIET                                                                          \
    try {                                                                                          \
        const tlbf_bridge::QuietConsole quiet_console_;
#define TLBF_SB_CATCH(where, doing)                                                                \
    }                                                                                              \
    catch (const tlbf_bridge::CallbackStop &stop)                                                  \
    {                                                                                              \
        return tlbf_bridge::fail(err, stop.code, "%s: force callback returned %d", where,          \
                                 stop.code);                                                       \
    }                                                                                              \
    catch (const std::exception &e)                                                                \
    {                                                                                              \
        return tlbf_bridge::fail_exception(err, where, doing, e);                                  \
    }                                                                                              \
    catch (...)                                                                                    \
    {                                                                                              \
        return tlbf_bridge::fail(err, TLBF_ESIMBODY, "%s: unknown C++ exception", where);          \
    }

/* ========================================== console (bridge_common.cpp) */

/* Mutes std::cout, std::cerr and std::clog while the bridge is inside
 * Simbody (CablePath, for one, writes to std::cout on every solve), and
 * restores their buffers and state flags afterwards. A process-wide count
 * makes it nest and work with several threads: the first guard in swaps the
 * buffers, the last one out restores them. Caveat (docs/bridge.md, "Errors
 * and output"): while any thread is inside such a call, C++ stream output of
 * every thread is muted, and a thread writing to std::cout at the very moment
 * of a swap races on the stream's buffer pointer, which iostreams do not
 * protect. C stdio (printf, the CLI) is never touched. */
class QuietConsole
{
  public:
    QuietConsole();
    ~QuietConsole();
    QuietConsole(const QuietConsole &) = delete;
    QuietConsole &operator=(const QuietConsole &) = delete;
    /* The user's force callback is not the bridge's call: it runs with the
     * streams restored (if no other thread is inside Simbody). */
    class Pause
    {
      public:
        Pause();
        ~Pause();
        Pause(const Pause &) = delete;
        Pause &operator=(const Pause &) = delete;
    };
};

/* ==================================== functions (bridge_builder.cpp) */

/* Owned, prepared deep copy of a tlbf_function; read-only after build and
 * shared by every element that evaluates it (safe across threads). */
using FnPtr = std::shared_ptr<tlbf_function>;

/* ========================================================== records */

struct AxisRec {
    Vec3 axis;
    FnPtr fn; /* null: constant 0 */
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

/* ============================ the function mobilizer (bridge_mobilizer.cpp) */

/* OpenSim's CustomJoint as a MobilizedBody::Custom with the exact HDot
 * (Simbody 3.7's FunctionBased gets it wrong when a rotation depends on
 * another mobility; docs/bridge.md, docs/math.md sec. 2). */
class FunctionJoint : public MobilizedBody::Custom::Implementation
{
  public:
    FunctionJoint(SimbodyMatterSubsystem &matter, int nmob, const AxisRec axes[6]);
    Implementation *clone() const override;
    void setMobilizedBody(MobilizedBodyIndex mb) { mb_ = mb; }
    /* Once, at build time, after realize(Instance) of the default state. */
    void setIndices(const State &s);

    Transform calcMobilizerTransformFromQ(const State &, int nq, const Real *q) const override;
    SpatialVec multiplyByHMatrix(const State &s, int, const Real *u) const override;
    void multiplyByHTranspose(const State &s, const SpatialVec &F, int, Real *f) const override;
    SpatialVec multiplyByHDotMatrix(const State &s, int, const Real *u) const override;
    void multiplyByHDotTranspose(const State &s, const SpatialVec &F, int, Real *f) const override;

  private:
    const Real *qOf(const State &s) const { return &s.getQ()[QIndex(q0_)]; }
    const Real *uOf(const State &s) const { return &s.getU()[UIndex(u0_)]; }
    void values(const Real *q, double x[6]) const;
    void partials(const Real *q, const Real *u, double x[6], double Fq[6][6],
                  double Fqd[6][6]) const;
    void rotationColumns(const double x[6], Vec3 W[3]) const;
    void calcH(const Real *q, Vec3 Hw[6], Vec3 Hv[6]) const;
    void calcHDot(const Real *q, const Real *u, Vec3 Dw[6], Vec3 Dv[6]) const;

    const SimbodyMatterSubsystem *matter_;
    int n_;
    AxisRec ax_[6];
    MobilizedBodyIndex mb_;
    int q0_ = 0, u0_ = 0; /* first q and u of this mobilizer, fixed per model */
};

/* ========================== the coupling constraint (bridge_coupling.cpp) */

/* All couplings q_dep - f(q_indep) = 0 as one holonomic Custom constraint. */
class CouplingConstraint : public Constraint::Custom::Implementation
{
  public:
    /* qbody[q], qoff[q]: the body (= MobilizedBodyIndex) of bridge
     * coordinate q and its index among that body's mobilities. */
    CouplingConstraint(SimbodyMatterSubsystem &matter, const std::vector<CouplingRec> &recs,
                       const std::vector<int> &qbody, const std::vector<int> &qoff);
    Implementation *clone() const override;
    /* Once, at build time, after realize(Instance) of the default state. */
    void setIndices(const Constraint &c, const State &s);

    void calcPositionErrors(const State &, const Array_<Transform, ConstrainedBodyIndex> &,
                            const Array_<Real, ConstrainedQIndex> &cq,
                            Array_<Real> &perr) const override;
    void calcPositionDotErrors(const State &s, const Array_<SpatialVec, ConstrainedBodyIndex> &,
                               const Array_<Real, ConstrainedQIndex> &cqd,
                               Array_<Real> &pverr) const override;
    void calcPositionDotDotErrors(const State &s, const Array_<SpatialVec, ConstrainedBodyIndex> &,
                                  const Array_<Real, ConstrainedQIndex> &cqdd,
                                  Array_<Real> &paerr) const override;
    void addInPositionConstraintForces(const State &s, const Array_<Real> &lambda,
                                       Array_<SpatialVec, ConstrainedBodyIndex> &,
                                       Array_<Real, ConstrainedQIndex> &qForces) const override;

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

  private:
    std::vector<Row> rows_;
};

/* ============================= the force subsystem (bridge_forces.cpp) */

struct IntegContext;

/* The bridge's whole force model as one ForceSubsystem: uniform gravity,
 * applied generalized forces stored in the State (tlbf_sb_forward_dynamics)
 * and the force callback of the integrator whose State is being realized.
 * That integrator is found through a pointer the State itself carries
 * (attachIntegrator), never through thread-local or global data. */
class BridgeForces : public ForceSubsystem::Guts
{
  public:
    BridgeForces(const Vec3 &g, std::vector<double> mass, std::vector<Vec3> com);
    BridgeForces *cloneImpl() const override;
    int realizeSubsystemTopologyImpl(State &s) const override;
    /* allocates the auxiliary states z (setAuxCount) */
    int realizeSubsystemModelImpl(State &s) const override;
    int realizeSubsystemDynamicsImpl(const State &s) const override;
    Real calcPotentialEnergy(const State &s) const override;

    /* Gravity as spatial forces at the body origins, in Ground (Position). */
    void gravityForces(const State &s, Vector_<SpatialVec> &F) const;
    /* Gravitational potential energy, zero at the ground origin (Position). */
    Real potential(const State &s) const;
    /* Applied generalized forces tau (nu) in s; NULL clears them. */
    void setApplied(State &s, const double *tau, int nu) const;
    /* The integrator whose callback supplies forces when s is realized;
     * NULL detaches (every state handed back to the user is detached). */
    void attachIntegrator(State &s, IntegContext *c) const;
    /* Number of auxiliary states z in s (a Model-stage choice: changing it
     * reallocates every continuous variable, so the caller restores q, u
     * and t; set_aux_count in bridge_integrator.cpp does). */
    int auxCount(const State &s) const;
    void setAuxCount(State &s, int nz) const;

  private:
    Vec3 g_;
    std::vector<double> mass_;
    std::vector<Vec3> com_;
    mutable DiscreteVariableIndex appliedIx_, integratorIx_, auxCountIx_;
};

} // namespace tlbf_bridge

/* ========================================================== handles */

struct tlbf_sb_builder {
    SimTK::Vec3 gravity;
    bool simbody_function_based = false;      /* reference only: see FunctionJoint */
    std::vector<tlbf_bridge::BodyRec> bodies; /* bodies[0] is ground (unused fields) */
    std::vector<tlbf_bridge::CouplingRec> couplings;
    int nq = 0;
};

struct tlbf_sb_model {
    SimTK::MultibodySystem sys;
    SimTK::SimbodyMatterSubsystem matter;
    SimTK::ForceSubsystem forces; /* handle; its guts are *fg */
    const tlbf_bridge::BridgeForces *fg = nullptr;
    SimTK::State defaultState;
    int nq = 0, nu = 0, nc = 0, nb = 0;
    std::vector<std::string> names;
    std::vector<int> first_q, body_nq;
    std::vector<int> qmap; /* bridge q index -> Simbody QIndex */
    bool qmap_identity = true;
    std::vector<int> dep_q;                     /* dependent coordinate of each coupling row */
    std::vector<char> dep_qdot_is_u;            /* its u is its qdot (not a ball/free angle) */
    std::vector<tlbf_bridge::CouplingRec> coup; /* the coupling rows, for the analytic Phi */
    bool analytic_phi = false;                  /* every coupled coordinate has u == qdot */
    tlbf_sb_model() : matter(sys) {}
};

struct tlbf_sb_state {
    SimTK::State own;
    const SimTK::State *cur = nullptr; /* &own, or the integrator's state for a view */
    bool view = false;
    bool applied_set = false; /* applied mobility forces are non-zero */
    /* workspaces sized at creation: no allocation in per-step calls */
    SimTK::Matrix mat;
    SimTK::Vector vec, vec2, vec3, qvec;
    SimTK::Vector_<SimTK::SpatialVec> bodyF;
    const SimTK::State &st() const { return *cur; }
};

namespace tlbf_bridge
{

/* What the force subsystem needs of the integrator that is stepping: the
 * user's callback, the read-only view it gets, and where a failure is kept.
 * Owned by the integrator; its State points here (BridgeForces). */
struct IntegContext {
    tlbf_sb_force_fn fn = nullptr;
    tlbf_sb_aux_fn aux = nullptr; /* instead of fn when there are auxiliary states */
    void *user = nullptr;
    const tlbf_sb_model *model = nullptr;
    tlbf_sb_state view;
    std::vector<double> tau;
    std::vector<double> z, zdot; /* auxiliary states and their rates (aux only) */
    int rc = 0;
    double t_fail = 0;
    long evals = 0;
};

/* ============================== arguments and helpers (bridge_common.cpp) */

bool finite3(const double v[3]);
/* "body 'name'" for a valid index, "body <index>" otherwise. */
std::string body_label(const tlbf_sb_model *m, int body);
/* "coordinate 3 (joint of body 'ulna')". */
std::string coordinate_label(const tlbf_sb_model *m, int q);
/* printf into a std::string (up to 255 characters). */
std::string format(const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 1, 2)))
#endif
    ;
int check_model_state(const tlbf_sb_model *m, const tlbf_sb_state *s, const char *where,
                      tlbf_error *err);
int check_body(const tlbf_sb_model *m, int body, const char *where, tlbf_error *err);
/* check_model_state, and the query's output array is given. */
int check_query(const tlbf_sb_model *m, const tlbf_sb_state *s, const void *out, const char *where,
                tlbf_error *err);
/* check_model_state, and the state is not a callback's read-only view. */
int check_writable(const tlbf_sb_model *m, const tlbf_sb_state *s, const char *where,
                   tlbf_error *err);
/* A caller's input vector v[0..n): present when n > 0, and finite. */
int check_input(const double *v, int n, const char *name, const char *where, tlbf_error *err);
/* Realize the state up to `stage` if it is not there yet (Simbody caches). */
void realize(const tlbf_sb_model *m, const tlbf_sb_state *s, Stage stage);
void copy_out(const Matrix &A, double *out);
/* The first n entries of v (a workspace may be longer than the result). */
void copy_out(const Vector &v, int n, double *out);

/* ================================================ states (bridge_state.cpp) */

/* Point s at its own State and size its workspaces for m. */
void init_state(const tlbf_sb_model *m, tlbf_sb_state *s);

} // namespace tlbf_bridge

#endif
