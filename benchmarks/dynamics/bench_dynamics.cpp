/* bench_dynamics - cost of the Simbody bridge's dynamics queries.
 *
 * Model: the 13-coordinate spatial chain of the bridge tests (gimbal,
 * universal, pin, 3-mobility function joint, pin, gimbal; 5 couplings, 2 of
 * them splines), built through the C builder.
 *
 * For each query it measures, in the same run and on the same System:
 *   bridge  - the C API call (after tlbf_sb_set_q, so every call recomputes),
 *   direct  - the same Simbody calls made directly on the same State,
 *   ref     - Simbody's own realize(Acceleration) after a q change,
 * and prints bridge/ref, bridge/direct (the bridge's overhead; aim <= 1.2)
 * (for Phi the bridge evaluates the couplings' gradients itself when every
 * coupled coordinate has u = qdot, and "direct" is Simbody's calcG)
 * and the absolute times. Each figure is the median over batches of the
 * per-call time (batches interleave all operations in rotating order, so
 * that a shared machine's load hits them alike; minima are printed too).
 * Also reported: realize(Acceleration) of the same chain
 * built with Simbody's MobilizedBody::FunctionBased (the bridge's own
 * function-joint mobilizer replaces it, see docs/bridge.md).
 *
 * Usage: bench_dynamics [--out DIR] [--batches N] [--reps N] */
#include "tlbf_simbody_cxx.hpp"

#include "../../tests/test_bridge_models.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

using namespace SimTK;

namespace {

struct Options {
    std::string out;
    int batches = 61;
    int reps = 40;
};

/* Interleaved timing: every batch runs every operation once (R calls), in a
 * rotating order, so that the load of a shared machine hits all of them
 * alike; each figure is the median over batches of the per-call time. */
struct Timer {
    std::vector<std::function<void(int)>> ops;
    std::vector<std::vector<double>> t;
    int add(std::function<void(int)> op)
    {
        ops.push_back(std::move(op));
        t.emplace_back();
        return (int)ops.size() - 1;
    }
    void run(int batches, int reps)
    {
        const int n = (int)ops.size();
        for (int k = 0; k < n; ++k) /* warm-up */
            for (int i = 0; i < reps; ++i)
                ops[(size_t)k](i);
        for (int b = 0; b < batches; ++b)
            for (int j = 0; j < n; ++j) {
                const int k = (j + b) % n;
                const auto t0 = std::chrono::steady_clock::now();
                for (int i = 0; i < reps; ++i)
                    ops[(size_t)k](i);
                const auto t1 = std::chrono::steady_clock::now();
                t[(size_t)k].push_back(std::chrono::duration<double, std::micro>(t1 - t0).count() /
                                       reps);
            }
    }
    double median(int k)
    {
        std::vector<double> v = t[(size_t)k];
        std::sort(v.begin(), v.end());
        return v[v.size() / 2];
    }
    double minimum(int k) { return *std::min_element(t[(size_t)k].begin(), t[(size_t)k].end()); }
};

struct QueryRow {
    std::string name;
    int ib, id;            /* timer indices */
    double bridge, direct; /* us, medians */
    double bridge_min = 0, direct_min = 0;
};

void check(int rc, const tlbf_error &err, const char *what)
{
    if (rc) {
        std::fprintf(stderr, "bench_dynamics: error: %s: %s\n", what, err.message);
        std::exit(1);
    }
}

} // namespace

int main(int argc, char **argv)
{
    Options o;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--out") && i + 1 < argc)
            o.out = argv[++i];
        else if (!std::strcmp(argv[i], "--batches") && i + 1 < argc)
            o.batches = std::max(3, std::atoi(argv[++i]));
        else if (!std::strcmp(argv[i], "--reps") && i + 1 < argc)
            o.reps = std::max(1, std::atoi(argv[++i]));
        else if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
            std::printf("usage: bench_dynamics [--out DIR] [--batches N] [--reps N]\n"
                        "Times the Simbody bridge's dynamics queries on a 13-coordinate coupled\n"
                        "chain against Simbody's realize(Acceleration) and direct Simbody calls.\n");
            return 0;
        } else {
            std::fprintf(stderr, "bench_dynamics: error: unknown argument '%s' (try --help)\n",
                         argv[i]);
            return 2;
        }
    }

    tlbf_error err{};
    tlbf_sb_model *m = nullptr;
    check(bm_build_chain13(5, &m, &err), err, "building the chain");
    const int n = tlbf_sb_nu(m), nc = tlbf_sb_nconstraints(m);
    tlbf_sb_state *s = nullptr;
    check(tlbf_sb_state_create(m, &s, &err), err, "state");

    /* two consistent configurations, alternated so that every call recomputes */
    unsigned long long seed = 42;
    double qa[2][13], ua[13], tau[13];
    for (int k = 0; k < 2; ++k) {
        check(bm_random_state(m, s, &seed, &err), err, "random state");
        tlbf_sb_get_q(m, s, qa[k]);
    }
    tlbf_sb_get_u(m, s, ua);
    for (int i = 0; i < n; ++i)
        tau[i] = bm_rand(&seed, -1, 1);

    const MultibodySystem &sys = tlbf_sb_cxx::system(m);
    const SimbodyMatterSubsystem &matter = tlbf_sb_cxx::matter(m);
    State &S = tlbf_sb_cxx::state(s);
    std::vector<int> qix((size_t)n);
    for (int i = 0; i < n; ++i)
        qix[(size_t)i] = tlbf_sb_cxx::q_index(m, i);
    auto set_q_direct = [&](int k) {
        Vector &Q = S.updQ();
        for (int i = 0; i < n; ++i)
            Q[qix[(size_t)i]] = qa[k & 1][i];
    };
    auto set_q_bridge = [&](int k) { tlbf_sb_set_q(m, s, qa[k & 1], nullptr); };

    std::vector<double> out((size_t)(n * n + 64));
    double *o1 = out.data();
    Matrix Mw;
    Vector vw, vw2;
    Vector_<SpatialVec> F;
    const int body = 6;
    const double st[3] = {0.02, -0.1, 0.03};
    const Vec3 stv(st[0], st[1], st[2]);
    auto copy_matrix = [&](const Matrix &A) {
        for (int j = 0; j < A.ncol(); ++j)
            for (int i = 0; i < A.nrow(); ++i)
                o1[i + A.nrow() * j] = A(i, j);
    };
    auto copy_vector = [&](const Vector &v) {
        for (int i = 0; i < v.size(); ++i)
            o1[i] = v[i];
    };

    const int B = o.batches, R = o.reps;
    std::printf("bench_dynamics: chain with nq = nu = %d, %d coupling rows; %d batches x %d "
                "calls, medians\n", n, nc, B, R);

    /* the peer: Simbody's realize(Acceleration) after a q change */
    check(tlbf_sb_set_u(m, s, ua, &err), err, "u");
    check(tlbf_sb_realize_acceleration(m, s, &err), err, "realize");
    Timer T;
    const int iref = T.add([&](int k) {
        set_q_direct(k);
        sys.realize(S, Stage::Acceleration);
    });
    const int irefPos = T.add([&](int k) {
        set_q_direct(k);
        sys.realize(S, Stage::Position);
    });
    const int irefVel = T.add([&](int k) {
        set_q_direct(k);
        sys.realize(S, Stage::Velocity);
    });

    std::vector<QueryRow> rows;
    rows.push_back(QueryRow{"M", T.add([&](int k) {
                        set_q_bridge(k);
                        tlbf_sb_mass_matrix(m, s, o1, nullptr);
                    }),
                    T.add([&](int k) {
                        set_q_direct(k);
                        sys.realize(S, Stage::Position);
                        matter.calcM(S, Mw);
                        copy_matrix(Mw);
                    }), 0.0, 0.0});
    rows.push_back(QueryRow{"b (Coriolis)", T.add([&](int k) {
                        set_q_bridge(k);
                        tlbf_sb_coriolis(m, s, o1, nullptr);
                    }),
                    T.add([&](int k) {
                        set_q_direct(k);
                        sys.realize(S, Stage::Velocity);
                        matter.calcResidualForceIgnoringConstraints(S, Vector(),
                                                                    Vector_<SpatialVec>(), Vector(),
                                                                    vw);
                        copy_vector(vw);
                    }), 0.0, 0.0});
    rows.push_back(QueryRow{"g (gravity)", T.add([&](int k) {
                        set_q_bridge(k);
                        tlbf_sb_gravity(m, s, o1, nullptr);
                    }),
                    T.add([&](int k) {
                        set_q_direct(k);
                        sys.realize(S, Stage::Position);
                        tlbf_sb_cxx::gravity_forces(m, S, F);
                        matter.multiplyBySystemJacobianTranspose(S, F, vw);
                        for (int i = 0; i < n; ++i)
                            o1[i] = -vw[i];
                    }), 0.0, 0.0});
    rows.push_back(QueryRow{"Phi", T.add([&](int k) {
                        set_q_bridge(k);
                        tlbf_sb_constraint_jacobian(m, s, o1, nullptr);
                    }),
                    T.add([&](int k) {
                        set_q_direct(k);
                        sys.realize(S, Stage::Velocity);
                        matter.calcG(S, Mw);
                        copy_matrix(Mw);
                    }), 0.0, 0.0});
    rows.push_back(QueryRow{"Phidot u", T.add([&](int k) {
                        set_q_bridge(k);
                        tlbf_sb_constraint_bias(m, s, o1, nullptr);
                    }),
                    T.add([&](int k) {
                        set_q_direct(k);
                        sys.realize(S, Stage::Velocity);
                        matter.calcBiasForAccelerationConstraints(S, vw);
                        copy_vector(vw);
                    }), 0.0, 0.0});
    rows.push_back(QueryRow{"station J + Jdot u", T.add([&](int k) {
                        set_q_bridge(k);
                        tlbf_sb_station_jacobian(m, s, body, st, o1, o1 + 3 * n, nullptr);
                    }),
                    T.add([&](int k) {
                        set_q_direct(k);
                        sys.realize(S, Stage::Velocity);
                        matter.calcStationJacobian(S, MobilizedBodyIndex(body), stv, Mw);
                        copy_matrix(Mw);
                        const Vec3 a = matter.calcBiasForStationJacobian(S, MobilizedBodyIndex(body), stv);
                        for (int i = 0; i < 3; ++i)
                            o1[3 * n + i] = a[i];
                    }), 0.0, 0.0});
    rows.push_back(QueryRow{"forward dynamics", T.add([&](int k) {
                        set_q_bridge(k);
                        tlbf_sb_forward_dynamics(m, s, tau, o1, o1 + n, nullptr);
                    }),
                    T.add([&](int k) {
                        set_q_direct(k);
                        sys.realize(S, Stage::Acceleration);
                        copy_vector(S.getUDot());
                        const Vector &L = matter.getConstraintMultipliers(S);
                        for (int i = 0; i < nc; ++i)
                            o1[n + i] = -L[i];
                    }), 0.0, 0.0});
    /* one full evaluation: what a task-space controller needs per step */
    double *Mo = out.data(), *bo = Mo + n * n;
    std::vector<double> more((size_t)(n + nc * n + 3 * n + 3));
    double *go = more.data(), *Po = go + n, *Jo = Po + nc * n, *jo = Jo + 3 * n;
    rows.push_back(QueryRow{"full (M, b, g, Phi, J)", T.add([&](int k) {
                        set_q_bridge(k);
                        tlbf_sb_mass_matrix(m, s, Mo, nullptr);
                        tlbf_sb_coriolis(m, s, bo, nullptr);
                        tlbf_sb_gravity(m, s, go, nullptr);
                        tlbf_sb_constraint_jacobian(m, s, Po, nullptr);
                        tlbf_sb_station_jacobian(m, s, body, st, Jo, jo, nullptr);
                    }),
                    T.add([&](int k) {
                        set_q_direct(k);
                        sys.realize(S, Stage::Velocity);
                        matter.calcM(S, Mw);
                        copy_matrix(Mw);
                        matter.calcResidualForceIgnoringConstraints(S, Vector(),
                                                                    Vector_<SpatialVec>(), Vector(),
                                                                    vw);
                        for (int i = 0; i < n; ++i)
                            bo[i] = vw[i];
                        tlbf_sb_cxx::gravity_forces(m, S, F);
                        matter.multiplyBySystemJacobianTranspose(S, F, vw2);
                        for (int i = 0; i < n; ++i)
                            go[i] = -vw2[i];
                        matter.calcG(S, Mw);
                        for (int j = 0; j < n; ++j)
                            for (int i = 0; i < nc; ++i)
                                Po[i + nc * j] = Mw(i, j);
                        matter.calcStationJacobian(S, MobilizedBodyIndex(body), stv, Mw);
                        for (int j = 0; j < n; ++j)
                            for (int i = 0; i < 3; ++i)
                                Jo[i + 3 * j] = Mw(i, j);
                        const Vec3 a = matter.calcBiasForStationJacobian(S, MobilizedBodyIndex(body), stv);
                        for (int i = 0; i < 3; ++i)
                            jo[i] = a[i];
                    }), 0.0, 0.0});

    /* the same chain with Simbody's own FunctionBased mobilizer */
    tlbf_sb_model *mfb = nullptr;
    check(bm_build_chain13_ex(5, 1, &mfb, &err), err, "FunctionBased chain");
    tlbf_sb_state *sfb = nullptr;
    check(tlbf_sb_state_create(mfb, &sfb, &err), err, "state");
    check(tlbf_sb_set_u(mfb, sfb, ua, &err), err, "u");
    State &Sfb = tlbf_sb_cxx::state(sfb);
    const MultibodySystem &sysfb = tlbf_sb_cxx::system(mfb);
    const int irefFB = T.add([&](int k) {
        Vector &Q = Sfb.updQ();
        for (int i = 0; i < n; ++i)
            Q[tlbf_sb_cxx::q_index(mfb, i)] = qa[k & 1][i];
        sysfb.realize(Sfb, Stage::Acceleration);
    });

    T.run(B, R);
    const double ref = T.median(iref), refPos = T.median(irefPos), refVel = T.median(irefVel),
                 refFB = T.median(irefFB);
    for (QueryRow &r : rows) {
        r.bridge = T.median(r.ib);
        r.direct = T.median(r.id);
        r.bridge_min = T.minimum(r.ib);
        r.direct_min = T.minimum(r.id);
    }
    const double refMin = T.minimum(iref);
    std::printf("\nreference: Simbody realize(Acceleration) %.3f us (Position %.3f us, Velocity "
                "%.3f us); with Simbody's FunctionBased mobilizer instead of the bridge's: %.3f us\n\n",
                ref, refPos, refVel, refFB);
    std::printf("%-24s %12s %12s %14s %16s %20s\n", "query", "bridge [us]", "direct [us]",
                "bridge/direct", "bridge/realizeA", "(minima: b/d, b/rA)");
    for (const QueryRow &r : rows)
        std::printf("%-24s %12.3f %12.3f %14.3f %16.3f %10.3f %9.3f\n", r.name.c_str(), r.bridge,
                    r.direct, r.bridge / r.direct, r.bridge / ref, r.bridge_min / r.direct_min,
                    r.bridge_min / refMin);
    double worst = 0;
    for (const QueryRow &r : rows)
        worst = std::max(worst, r.bridge / r.direct);
    std::printf("\nworst bridge/direct overhead: %.3f (aim <= 1.2)\n", worst);

    if (!o.out.empty()) {
        const std::string csv = o.out + "/bench_dynamics.csv", js = o.out + "/bench_dynamics.json";
        FILE *f = std::fopen(csv.c_str(), "w");
        FILE *g = f ? std::fopen(js.c_str(), "w") : nullptr;
        if (!f || !g) {
            std::fprintf(stderr, "bench_dynamics: error: cannot write %s (does the folder "
                         "exist?)\n", f ? js.c_str() : csv.c_str());
            if (f)
                std::fclose(f);
            return 1;
        }
        std::fprintf(f, "query,bridge_us,direct_us,bridge_over_direct,bridge_over_realize_acc,"
                        "bridge_min_us,direct_min_us\n");
        std::fprintf(f, "realize(Acceleration),%.6f,%.6f,1,1,%.6f,%.6f\n", ref, ref, refMin,
                     refMin);
        std::fprintf(f, "realize(Acceleration) FunctionBased,%.6f,%.6f,1,%.6f,,\n", refFB, refFB,
                     refFB / ref);
        for (const QueryRow &r : rows)
            std::fprintf(f, "%s,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n", r.name.c_str(), r.bridge,
                         r.direct, r.bridge / r.direct, r.bridge / ref, r.bridge_min,
                         r.direct_min);
        std::fprintf(g, "{\n  \"model\": {\"nq\": %d, \"nconstraints\": %d},\n", n, nc);
        std::fprintf(g, "  \"batches\": %d, \"reps\": %d,\n", B, R);
        std::fprintf(g, "  \"realize_acceleration_us\": %.6f,\n  \"realize_position_us\": %.6f,\n"
                        "  \"realize_velocity_us\": %.6f,\n"
                        "  \"realize_acceleration_function_based_us\": %.6f,\n",
                     ref, refPos, refVel, refFB);
        std::fprintf(g, "  \"queries\": [\n");
        for (size_t i = 0; i < rows.size(); ++i)
            std::fprintf(g, "    {\"query\": \"%s\", \"bridge_us\": %.6f, \"direct_us\": %.6f, "
                            "\"bridge_over_direct\": %.6f, \"bridge_over_realize_acc\": %.6f}%s\n",
                         rows[i].name.c_str(), rows[i].bridge, rows[i].direct,
                         rows[i].bridge / rows[i].direct, rows[i].bridge / ref,
                         i + 1 < rows.size() ? "," : "");
        std::fprintf(g, "  ]\n}\n");
        std::fclose(f);
        std::fclose(g);
        std::printf("wrote %s and %s\n", csv.c_str(), js.c_str());
    }
    tlbf_sb_state_free(sfb);
    tlbf_sb_model_free(mfb);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
    return 0;
}
