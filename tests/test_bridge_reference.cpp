/* test_bridge_reference.cpp - the bridge against the same model built
 * directly with Simbody's stock components, an independent implementation
 * of everything the bridge replaces:
 *   bridge                          stock Simbody reference
 *   function-joint mobilizer        MobilizedBody::FunctionBased
 *   one Custom coupling constraint  one Constraint::CoordinateCoupler per row
 *   own force subsystem (gravity)   GeneralForceSubsystem + Force::Gravity
 *   applied tau                     Force::DiscreteForces
 * The function joint here has each rotation driven by its own mobility, the
 * case where FunctionBased is right (docs/bridge.md). Compared: M, b, g,
 * Phi, Phidot u, udot and lambda, station Jacobian and bias, energies. */
#include "tlbf_simbody_cxx.hpp"

#include "test_bridge_models.h"

#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
extern "C" {
#include <cmocka.h> /* neither has C++ guards of its own */
#include "tlbf_test_util.h"
}

#include <cmath>
#include <cstdio>
#include <vector>

using namespace SimTK;

namespace
{

Transform to_simtk(const tlbf_sb_transform &X)
{
    Mat33 R;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            R(i, j) = X.R[i + 3 * j];
    Rotation rot;
    rot.setRotationFromApproximateMat33(R);
    return Transform(rot, Vec3(X.p[0], X.p[1], X.p[2]));
}

struct BodySpec {
    tlbf_sb_joint_type type;
    tlbf_sb_transform X_PF, X_BM;
    double mass;
    const double *com, *I;
};

const double I1[6] = {0.02, 0.015, 0.01, 0.001, -0.0005, 0.0008};
const double I2[6] = {0.01, 0.012, 0.006, 0.0, 0.0002, 0.0};
const double C1[3] = {0.02, -0.15, 0.01}, C2[3] = {-0.01, -0.12, 0.02};
const double GRAV[3] = {0, -9.80665, 0};

std::vector<BodySpec> specs()
{
    return {
        {TLBF_SB_GIMBAL, bm_xform(0.1, 0.2, -0.1, 0, 0, 0), bm_xform(0, 0, 0, 0, 0.05, 0), 1.5, C1,
         I1},
        {TLBF_SB_UNIVERSAL, bm_xform(0, 0.3, 0, 0.01, -0.3, 0.0), bm_xform(0.2, 0, 0, 0, 0.02, 0),
         1.2, C2, I2},
        {TLBF_SB_PIN, bm_xform(0.4, 0, 0.2, 0.0, -0.25, 0.02), bm_identity(), 0.9, C1, I1},
        {TLBF_SB_FUNCTION, bm_xform(0, 0, 0.3, 0.0, -0.3, 0.0), bm_identity(), 1.1, C2, I2},
        {TLBF_SB_PIN, bm_xform(-0.2, 0.1, 0, 0.0, -0.28, 0.0), bm_identity(), 0.8, C1, I1},
        {TLBF_SB_GIMBAL, bm_xform(0, 0, 0, 0.02, -0.3, 0.0), bm_xform(0.1, -0.1, 0, 0, 0, 0), 0.6,
         C2, I2},
    };
}

/* function joint (mobilities m0, m1, m2): x rot = m0, y rot = 0.7 m1 + 0.1,
 * z rot = m2, x translation = 0.05 m2 + 0.01 */
const double FJ_SLOPE[6] = {1.0, 0.7, 1.0, 0.05, 0, 0};
const double FJ_OFF[6] = {0.0, 0.1, 0.0, 0.01, 0, 0};
const int FJ_ARG[6] = {0, 1, 2, 2, -1, -1};
/* couplings: q3 = 0.5 q0 - 0.2 q1 + 0.1; q9 = 0.3 q6 - 0.25 q7; q12 = -0.4 q8 + 0.05 */
struct Coupling {
    int dep;
    std::vector<int> ind;
    std::vector<double> c; /* slopes then intercept */
};
std::vector<Coupling> couplings()
{
    return {{3, {0, 1}, {0.5, -0.2, 0.1}}, {9, {6, 7}, {0.3, -0.25, 0.0}}, {12, {8}, {-0.4, 0.05}}};
}

tlbf_sb_model *build_bridge()
{
    tlbf_error err{};
    tlbf_sb_builder *b = nullptr;
    if (tlbf_sb_builder_create(GRAV, &b, &err)) return nullptr;
    std::vector<tlbf_function> fns(16);
    int nf = 0;
    int parent = 0;
    for (const BodySpec &sp : specs()) {
        tlbf_sb_joint j = bm_joint(sp.type, sp.X_PF, sp.X_BM);
        if (sp.type == TLBF_SB_FUNCTION) {
            j.n_mobilities = 3;
            for (int a = 0; a < 6; ++a) {
                j.axes[a].axis[a % 3] = 1.0;
                if (FJ_ARG[a] < 0) continue;
                tlbf_function_make_linear(&fns[(size_t)nf], 1, &FJ_SLOPE[a], FJ_OFF[a], nullptr);
                j.axes[a].function = &fns[(size_t)nf++];
                j.axes[a].n_args = 1;
                j.axes[a].args[0] = FJ_ARG[a];
            }
        }
        int body, q0;
        if (tlbf_sb_add_body(b, "body", sp.mass, sp.com, sp.I, parent, &j, &body, &q0, &err)) {
            print_message("%s\n", err.message);
            tlbf_sb_builder_free(b);
            return nullptr;
        }
        parent = body;
    }
    for (const Coupling &c : couplings()) {
        tlbf_function_make_linear(&fns[(size_t)nf], (int)c.ind.size(), c.c.data(), c.c.back(),
                                  nullptr);
        if (tlbf_sb_add_coupling(b, c.dep, (int)c.ind.size(), c.ind.data(), &fns[(size_t)nf++],
                                 &err)) {
            print_message("%s\n", err.message);
            tlbf_sb_builder_free(b);
            return nullptr;
        }
    }
    tlbf_sb_model *m = nullptr;
    if (tlbf_sb_build(b, &m, &err)) print_message("%s\n", err.message);
    for (int i = 0; i < nf; ++i)
        tlbf_function_free(&fns[(size_t)i]);
    return m;
}

/* The stock Simbody model. */
struct Stock {
    MultibodySystem sys;
    SimbodyMatterSubsystem matter;
    GeneralForceSubsystem forces;
    Force::Gravity gravity;
    Force::DiscreteForces applied;
    std::vector<MobilizedBody> mob;
    Stock() : matter(sys), forces(sys)
    {
        gravity = Force::Gravity(forces, matter, Vec3(GRAV[0], GRAV[1], GRAV[2]));
        applied = Force::DiscreteForces(forces, matter);
        mob.push_back(matter.Ground());
        for (const BodySpec &sp : specs()) {
            const Vec3 com(sp.com[0], sp.com[1], sp.com[2]);
            const Inertia Ic(Vec3(sp.I[0], sp.I[1], sp.I[2]), Vec3(sp.I[3], sp.I[4], sp.I[5]));
            Body::Rigid body(MassProperties(sp.mass, com, Ic.shiftFromMassCenter(com, sp.mass)));
            const Transform XF = to_simtk(sp.X_PF), XM = to_simtk(sp.X_BM);
            MobilizedBody &P = mob.back();
            switch (sp.type) {
            case TLBF_SB_GIMBAL: mob.push_back(MobilizedBody::Gimbal(P, XF, body, XM)); break;
            case TLBF_SB_UNIVERSAL: mob.push_back(MobilizedBody::Universal(P, XF, body, XM)); break;
            case TLBF_SB_PIN: mob.push_back(MobilizedBody::Pin(P, XF, body, XM)); break;
            default: {
                std::vector<const SimTK::Function *> f;
                std::vector<std::vector<int>> idx;
                std::vector<Vec3> axes;
                for (int a = 0; a < 6; ++a) {
                    Vec3 ax(0);
                    ax[a % 3] = 1;
                    axes.push_back(ax);
                    if (FJ_ARG[a] < 0) {
                        f.push_back(new SimTK::Function::Constant(0, 0));
                        idx.push_back({});
                    } else {
                        f.push_back(
                            new SimTK::Function::Linear(Vector(Vec2(FJ_SLOPE[a], FJ_OFF[a]))));
                        idx.push_back({FJ_ARG[a]});
                    }
                }
                mob.push_back(MobilizedBody::FunctionBased(P, XF, body, XM, 3, f, idx, axes));
            }
            }
        }
        /* q index -> (mobilized body, which q): all joints here have u = qdot */
        const int first[6] = {0, 3, 5, 6, 9, 10};
        auto where = [&](int q, MobilizedBodyIndex &b, MobilizerQIndex &w) {
            int k = 5;
            while (first[k] > q)
                --k;
            b = MobilizedBodyIndex(k + 1);
            w = MobilizerQIndex(q - first[k]);
        };
        for (const Coupling &c : couplings()) {
            /* CoordinateCoupler enforces f(q) = 0 with q = (q_dep, q_ind...):
             * coefficients [1, -slopes..., -intercept] */
            std::vector<MobilizedBodyIndex> bodies;
            std::vector<MobilizerQIndex> which;
            Vector coef((int)c.ind.size() + 2);
            MobilizedBodyIndex bi;
            MobilizerQIndex wi;
            where(c.dep, bi, wi);
            bodies.push_back(bi);
            which.push_back(wi);
            coef[0] = 1;
            for (size_t k = 0; k < c.ind.size(); ++k) {
                where(c.ind[k], bi, wi);
                bodies.push_back(bi);
                which.push_back(wi);
                coef[(int)k + 1] = -c.c[k];
            }
            coef[(int)c.ind.size() + 1] = -c.c.back();
            Constraint::CoordinateCoupler(matter, new SimTK::Function::Linear(coef), bodies, which);
        }
    }
};

double maxdiff(const double *a, const double *b, int n)
{
    double d = 0;
    for (int i = 0; i < n; ++i)
        d = std::max(d, std::fabs(a[i] - b[i]));
    return d;
}

void test_bridge_matches_stock_simbody(void **)
{
    tlbf_error err{};
    tlbf_sb_model *m = build_bridge();
    assert_non_null(m);
    const int n = tlbf_sb_nu(m), nc = tlbf_sb_nconstraints(m);
    assert_int_equal(n, 13);
    assert_int_equal(nc, 3);
    tlbf_sb_state *s = nullptr;
    assert_int_equal(tlbf_sb_state_create(m, &s, &err), 0);
    Stock ref;
    State S = ref.sys.realizeTopology();
    ref.sys.realizeModel(S);
    assert_int_equal(S.getNQ(), 13);
    unsigned long long seed = 1234;
    double worst[10] = {0};
    const char *names[10] = {"M",    "b",      "g", "Phi",    "Phidot u",
                             "udot", "lambda", "J", "Jdot u", "energy"};
    for (int trial = 0; trial < 10; ++trial) {
        assert_int_equal(bm_random_state(m, s, &seed, &err), 0);
        double q[13], u[13], tau[13];
        tlbf_sb_get_q(m, s, q);
        tlbf_sb_get_u(m, s, u);
        for (int i = 0; i < n; ++i) {
            tau[i] = bm_rand(&seed, -3, 3);
            S.updQ()[i] = q[i];
            S.updU()[i] = u[i];
        }
        Vector tv(n, tau);
        ref.applied.setAllMobilityForces(S, tv);
        ref.sys.realize(S, Stage::Acceleration);

        /* bridge */
        double M[169], b[13], g[13], Phi[39], bias[3], udot[13], lam[3], J[39], jb[3];
        const double st[3] = {0.02, -0.1, 0.03};
        assert_int_equal(tlbf_sb_mass_matrix(m, s, M, &err), 0);
        assert_int_equal(tlbf_sb_coriolis(m, s, b, &err), 0);
        assert_int_equal(tlbf_sb_gravity(m, s, g, &err), 0);
        assert_int_equal(tlbf_sb_constraint_jacobian(m, s, Phi, &err), 0);
        assert_int_equal(tlbf_sb_constraint_bias(m, s, bias, &err), 0);
        assert_int_equal(tlbf_sb_forward_dynamics(m, s, tau, udot, lam, &err), 0);
        assert_int_equal(tlbf_sb_station_jacobian(m, s, 6, st, J, jb, &err), 0);
        double K, V;
        assert_int_equal(tlbf_sb_energy(m, s, &K, &V, &err), 0);

        /* stock */
        Matrix Mr, Gr, Jr;
        Vector br, gr, biasr;
        ref.matter.calcM(S, Mr);
        ref.matter.calcResidualForceIgnoringConstraints(S, Vector(), Vector_<SpatialVec>(),
                                                        Vector(), br);
        ref.matter.multiplyBySystemJacobianTranspose(S, ref.gravity.getBodyForces(S), gr);
        ref.matter.calcG(S, Gr);
        ref.matter.calcBiasForAccelerationConstraints(S, biasr);
        ref.matter.calcStationJacobian(S, MobilizedBodyIndex(6), Vec3(st[0], st[1], st[2]), Jr);
        const Vec3 jbr = ref.matter.calcBiasForStationJacobian(S, MobilizedBodyIndex(6),
                                                               Vec3(st[0], st[1], st[2]));
        double t[169];
        auto cm = [&](const Matrix &A) {
            for (int j = 0; j < A.ncol(); ++j)
                for (int i = 0; i < A.nrow(); ++i)
                    t[i + A.nrow() * j] = A(i, j);
        };
        cm(Mr);
        worst[0] = std::max(worst[0], maxdiff(M, t, 169));
        for (int i = 0; i < n; ++i)
            t[i] = br[i];
        worst[1] = std::max(worst[1], maxdiff(b, t, n));
        for (int i = 0; i < n; ++i)
            t[i] = -gr[i];
        worst[2] = std::max(worst[2], maxdiff(g, t, n));
        cm(Gr);
        worst[3] = std::max(worst[3], maxdiff(Phi, t, nc * n));
        for (int i = 0; i < nc; ++i)
            t[i] = biasr[i];
        worst[4] = std::max(worst[4], maxdiff(bias, t, nc));
        double scale = 1.0;
        for (int i = 0; i < n; ++i) {
            t[i] = S.getUDot()[i];
            scale = std::max(scale, std::fabs(t[i]));
        }
        worst[5] = std::max(worst[5], maxdiff(udot, t, n) / scale);
        const Vector &L = ref.matter.getConstraintMultipliers(S);
        for (int i = 0; i < nc; ++i)
            t[i] = -L[i];
        worst[6] = std::max(worst[6], maxdiff(lam, t, nc));
        cm(Jr);
        worst[7] = std::max(worst[7], maxdiff(J, t, 3 * n));
        for (int i = 0; i < 3; ++i)
            t[i] = jbr[i];
        worst[8] = std::max(worst[8], maxdiff(jb, t, 3));
        const double Er = ref.sys.calcKineticEnergy(S) + ref.gravity.getPotentialEnergy(S);
        worst[9] = std::max(worst[9], std::fabs(K + V - Er));
    }
    for (int k = 0; k < 10; ++k) {
        print_message("bridge vs stock Simbody: %-8s max |diff| %.3g\n", names[k], worst[k]);
        assert_true(worst[k] < 1e-10);
    }
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

/* The reason the bridge has its own function-joint mobilizer: with a
 * rotation function of two mobilities, FunctionBased's bias term is off
 * while the bridge's matches finite differences (asserted in test_bridge.c).
 * Here the two are compared on the test chain: positions, M and J agree
 * exactly (same kinematics); the bias terms differ. Printed, and the
 * kinematic agreement asserted. */
void test_function_joint_vs_function_based(void **)
{
    tlbf_error err{};
    tlbf_sb_model *a = nullptr, *b = nullptr;
    assert_int_equal(bm_build_chain13_ex(0, 0, &a, &err), 0);
    assert_int_equal(bm_build_chain13_ex(0, 1, &b, &err), 0);
    tlbf_sb_state *sa = nullptr, *sb = nullptr;
    assert_int_equal(tlbf_sb_state_create(a, &sa, &err), 0);
    assert_int_equal(tlbf_sb_state_create(b, &sb, &err), 0);
    unsigned long long seed = 99;
    double dM = 0, dJ = 0, dp = 0, dbias = 0;
    for (int trial = 0; trial < 5; ++trial) {
        assert_int_equal(bm_random_state(a, sa, &seed, &err), 0);
        double q[13], u[13];
        tlbf_sb_get_q(a, sa, q);
        tlbf_sb_get_u(a, sa, u);
        assert_int_equal(tlbf_sb_set_q(b, sb, q, &err), 0);
        assert_int_equal(tlbf_sb_set_u(b, sb, u, &err), 0);
        double Ma[169], Mb[169], Ja[39], Jb[39], ba[3], bb[3], pa[3], pb[3];
        const double st[3] = {0.1, -0.2, 0.05};
        assert_int_equal(tlbf_sb_mass_matrix(a, sa, Ma, &err), 0);
        assert_int_equal(tlbf_sb_mass_matrix(b, sb, Mb, &err), 0);
        assert_int_equal(tlbf_sb_station_jacobian(a, sa, 6, st, Ja, ba, &err), 0);
        assert_int_equal(tlbf_sb_station_jacobian(b, sb, 6, st, Jb, bb, &err), 0);
        assert_int_equal(tlbf_sb_station_position(a, sa, 6, st, pa, &err), 0);
        assert_int_equal(tlbf_sb_station_position(b, sb, 6, st, pb, &err), 0);
        dM = std::max(dM, maxdiff(Ma, Mb, 169));
        dJ = std::max(dJ, maxdiff(Ja, Jb, 39));
        dp = std::max(dp, maxdiff(pa, pb, 3));
        dbias = std::max(dbias, maxdiff(ba, bb, 3));
    }
    print_message("bridge function joint vs Simbody FunctionBased (rotation z = 0.5 m0 + m2): "
                  "position %.3g, M %.3g, J %.3g; Jdot u differs by %.3g m/s^2\n",
                  dp, dM, dJ, dbias);
    assert_true(dp < 1e-14);
    assert_true(dM < 1e-12);
    assert_true(dJ < 1e-12);
    tlbf_sb_state_free(sa);
    tlbf_sb_state_free(sb);
    tlbf_sb_model_free(a);
    tlbf_sb_model_free(b);
}

/* The bridge's analytic Phi (couplings on u = qdot joints) against
 * Simbody's calcG on the same State, with spline couplings. */
void test_analytic_phi_equals_calcG(void **)
{
    tlbf_error err{};
    tlbf_sb_model *m = nullptr;
    assert_int_equal(bm_build_chain13(5, &m, &err), 0);
    tlbf_sb_state *s = nullptr;
    assert_int_equal(tlbf_sb_state_create(m, &s, &err), 0);
    unsigned long long seed = 5;
    double worst = 0;
    for (int trial = 0; trial < 10; ++trial) {
        assert_int_equal(bm_random_state(m, s, &seed, &err), 0);
        double Phi[5 * 13];
        assert_int_equal(tlbf_sb_constraint_jacobian(m, s, Phi, &err), 0);
        State &S = tlbf_sb_cxx::state(s);
        tlbf_sb_cxx::system(m).realize(S, Stage::Velocity);
        Matrix G;
        tlbf_sb_cxx::matter(m).calcG(S, G);
        assert_int_equal(G.nrow(), 5);
        for (int j = 0; j < 13; ++j)
            for (int i = 0; i < 5; ++i)
                worst = std::max(worst, std::fabs(Phi[i + 5 * j] - G(i, j)));
    }
    print_message("analytic Phi vs Simbody calcG (5 couplings, 2 splines): %.3g\n", worst);
    assert_true(worst < 1e-14);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

} // namespace

int main()
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bridge_matches_stock_simbody),
        cmocka_unit_test(test_function_joint_vs_function_based),
        cmocka_unit_test(test_analytic_phi_equals_calcG),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
