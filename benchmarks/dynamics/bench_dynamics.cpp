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
 * Beside the times: instructions per call (perf counters when the kernel
 * gives them, callgrind when run under it) and their ratios, and the record
 * DIR/bench_dynamics.json (docs/benchmarks.md).
 *
 * Usage: bench_dynamics [--out DIR] [--batches N] [--reps N] [--quick] [--callgrind]
 * (callgrind mode: one batch, each operation's batch dumped as its own region) */
#include "tlbf_bench.h"
#include "tlbf_simbody_cxx.hpp"

#include "../../tests/test_bridge_models.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

using namespace SimTK;

extern "C" void openblas_set_num_threads(int num_threads);

namespace
{

struct Options {
    std::string out;
    int batches = 61;
    int reps = 40;
    int quick = 0, callgrind = 0;
};

/* Interleaved timing: every batch runs every operation once (R calls), in a
 * rotating order, so that the load of a shared machine hits all of them
 * alike; each figure is the median over batches of the per-call time. In
 * callgrind mode each operation's batch is one dumped region. */
struct Timer {
    tlbf_bench *bench = nullptr;
    std::vector<std::function<void(int)>> ops;
    std::vector<std::string> names;
    std::vector<std::vector<double>> t;
    std::vector<tlbf_bench_series> series;
    ~Timer()
    {
        for (tlbf_bench_series &s : series)
            tlbf_bench_series_free(&s);
    }
    int add(const std::string &name, std::function<void(int)> op)
    {
        ops.push_back(std::move(op));
        names.push_back(name);
        t.emplace_back();
        return (int)ops.size() - 1;
    }
    int run(int batches, int reps, tlbf_error *err)
    {
        const int n = (int)ops.size();
        series.assign((size_t)n, tlbf_bench_series{});
        for (int k = 0; k < n; ++k)
            if (tlbf_bench_series_init(&series[(size_t)k], batches, err)) return -1;
        for (int k = 0; k < n; ++k) /* warm-up */
            for (int i = 0; i < reps; ++i)
                ops[(size_t)k](i);
        for (int b = 0; b < batches; ++b)
            for (int j = 0; j < n; ++j) {
                const int k = (j + b) % n;
                tlbf_bench_mark m = tlbf_bench_start(bench);
                for (int i = 0; i < reps; ++i)
                    ops[(size_t)k](i);
                tlbf_bench_sample x = tlbf_bench_stop(bench, &m);
                t[(size_t)k].push_back(x.us / reps);
                tlbf_bench_series_push(&series[(size_t)k], &x, reps);
                if (bench->mode == TLBF_BENCH_CALLGRIND)
                    tlbf_bench_series_callgrind(
                        &series[(size_t)k], tlbf_bench_dump(bench, names[(size_t)k].c_str()), reps);
            }
        return 0;
    }
    double median(int k)
    {
        std::vector<double> v = t[(size_t)k];
        std::sort(v.begin(), v.end());
        return v[v.size() / 2];
    }
    double minimum(int k) { return *std::min_element(t[(size_t)k].begin(), t[(size_t)k].end()); }
    /* instructions per call: callgrind's in callgrind mode, else perf's */
    tlbf_bench_figure figure(int k, const char *name)
    {
        tlbf_bench_figure f;
        tlbf_bench_figure_init(&f, name, "call");
        tlbf_bench_series_summary(&series[(size_t)k], &f);
        return f;
    }
};

struct QueryRow {
    std::string name, id;
    int ib, id_direct;             /* timer indices */
    double bridge = 0, direct = 0; /* us, medians */
    double bridge_min = 0, direct_min = 0;
};

void check(int rc, const tlbf_error &err, const char *what)
{
    if (rc) {
        std::fprintf(stderr, "bench_dynamics: error: %s: %s\n", what, err.message);
        std::exit(1);
    }
}

/* The chain, its state, two configurations and the scratch of the direct calls. */
struct Chain {
    tlbf_sb_model *m = nullptr;
    tlbf_sb_state *s = nullptr;
    int n = 0, nc = 0;
    double qa[2][13], ua[13], tau[13];
    const MultibodySystem *sys = nullptr;
    const SimbodyMatterSubsystem *matter = nullptr;
    State *S = nullptr;
    std::vector<int> qix;
    std::vector<double> out, more;
    Matrix Mw;
    Vector vw, vw2;
    Vector_<SpatialVec> F;
    const int body = 6;
    const double st[3] = {0.02, -0.1, 0.03};
    Vec3 stv{0.02, -0.1, 0.03};

    void build(tlbf_error &err)
    {
        check(bm_build_chain13(5, &m, &err), err, "building the chain");
        n = tlbf_sb_nu(m);
        nc = tlbf_sb_nconstraints(m);
        check(tlbf_sb_state_create(m, &s, &err), err, "state");
        /* two consistent configurations, alternated so that every call recomputes */
        unsigned long long seed = 42;
        for (int k = 0; k < 2; ++k) {
            check(bm_random_state(m, s, &seed, &err), err, "random state");
            tlbf_sb_get_q(m, s, qa[k]);
        }
        tlbf_sb_get_u(m, s, ua);
        for (int i = 0; i < n; ++i)
            tau[i] = bm_rand(&seed, -1, 1);
        sys = &tlbf_sb_cxx::system(m);
        matter = &tlbf_sb_cxx::matter(m);
        S = &tlbf_sb_cxx::state(s);
        qix.resize((size_t)n);
        for (int i = 0; i < n; ++i)
            qix[(size_t)i] = tlbf_sb_cxx::q_index(m, i);
        out.assign((size_t)(n * n + 64), 0.0);
        more.assign((size_t)(n + nc * n + 3 * n + 3), 0.0);
        check(tlbf_sb_set_u(m, s, ua, &err), err, "u");
        check(tlbf_sb_realize_acceleration(m, s, &err), err, "realize");
    }
    void set_q_direct(int k)
    {
        Vector &Q = S->updQ();
        for (int i = 0; i < n; ++i)
            Q[qix[(size_t)i]] = qa[k & 1][i];
    }
    void set_q_bridge(int k) { tlbf_sb_set_q(m, s, qa[k & 1], nullptr); }
    void copy_matrix(const Matrix &A)
    {
        for (int j = 0; j < A.ncol(); ++j)
            for (int i = 0; i < A.nrow(); ++i)
                out[(size_t)(i + A.nrow() * j)] = A(i, j);
    }
    void copy_vector(const Vector &v)
    {
        for (int i = 0; i < v.size(); ++i)
            out[(size_t)i] = v[i];
    }
};

/* the single queries: bridge call and the same Simbody calls made directly */
void add_single_queries(Chain &c, Timer &T, std::vector<QueryRow> &rows)
{
    double *o1 = c.out.data();
    auto row = [&](const char *name, const char *id, std::function<void(int)> bridge,
                   std::function<void(int)> direct) {
        const int ib = T.add(std::string(id) + "/bridge", std::move(bridge));
        const int idd = T.add(std::string(id) + "/direct", std::move(direct));
        rows.push_back(QueryRow{name, id, ib, idd});
    };
    row(
        "M", "mass_matrix",
        [&c, o1](int k) {
            c.set_q_bridge(k);
            tlbf_sb_mass_matrix(c.m, c.s, o1, nullptr);
        },
        [&c](int k) {
            c.set_q_direct(k);
            c.sys->realize(*c.S, Stage::Position);
            c.matter->calcM(*c.S, c.Mw);
            c.copy_matrix(c.Mw);
        });
    row(
        "b (Coriolis)", "coriolis",
        [&c, o1](int k) {
            c.set_q_bridge(k);
            tlbf_sb_coriolis(c.m, c.s, o1, nullptr);
        },
        [&c](int k) {
            c.set_q_direct(k);
            c.sys->realize(*c.S, Stage::Velocity);
            c.matter->calcResidualForceIgnoringConstraints(*c.S, Vector(), Vector_<SpatialVec>(),
                                                           Vector(), c.vw);
            c.copy_vector(c.vw);
        });
    row(
        "g (gravity)", "gravity",
        [&c, o1](int k) {
            c.set_q_bridge(k);
            tlbf_sb_gravity(c.m, c.s, o1, nullptr);
        },
        [&c, o1](int k) {
            c.set_q_direct(k);
            c.sys->realize(*c.S, Stage::Position);
            tlbf_sb_cxx::gravity_forces(c.m, *c.S, c.F);
            c.matter->multiplyBySystemJacobianTranspose(*c.S, c.F, c.vw);
            for (int i = 0; i < c.n; ++i)
                o1[i] = -c.vw[i];
        });
    row(
        "Phi", "constraint_jacobian",
        [&c, o1](int k) {
            c.set_q_bridge(k);
            tlbf_sb_constraint_jacobian(c.m, c.s, o1, nullptr);
        },
        [&c](int k) {
            c.set_q_direct(k);
            c.sys->realize(*c.S, Stage::Velocity);
            c.matter->calcG(*c.S, c.Mw);
            c.copy_matrix(c.Mw);
        });
    row(
        "Phidot u", "constraint_bias",
        [&c, o1](int k) {
            c.set_q_bridge(k);
            tlbf_sb_constraint_bias(c.m, c.s, o1, nullptr);
        },
        [&c](int k) {
            c.set_q_direct(k);
            c.sys->realize(*c.S, Stage::Velocity);
            c.matter->calcBiasForAccelerationConstraints(*c.S, c.vw);
            c.copy_vector(c.vw);
        });
    row(
        "station J + Jdot u", "station_jacobian",
        [&c, o1](int k) {
            c.set_q_bridge(k);
            tlbf_sb_station_jacobian(c.m, c.s, c.body, c.st, o1, o1 + 3 * c.n, nullptr);
        },
        [&c, o1](int k) {
            c.set_q_direct(k);
            c.sys->realize(*c.S, Stage::Velocity);
            c.matter->calcStationJacobian(*c.S, MobilizedBodyIndex(c.body), c.stv, c.Mw);
            c.copy_matrix(c.Mw);
            const Vec3 a =
                c.matter->calcBiasForStationJacobian(*c.S, MobilizedBodyIndex(c.body), c.stv);
            for (int i = 0; i < 3; ++i)
                o1[3 * c.n + i] = a[i];
        });
    row(
        "forward dynamics", "forward_dynamics",
        [&c, o1](int k) {
            c.set_q_bridge(k);
            tlbf_sb_forward_dynamics(c.m, c.s, c.tau, o1, o1 + c.n, nullptr);
        },
        [&c, o1](int k) {
            c.set_q_direct(k);
            c.sys->realize(*c.S, Stage::Acceleration);
            c.copy_vector(c.S->getUDot());
            const Vector &L = c.matter->getConstraintMultipliers(*c.S);
            for (int i = 0; i < c.nc; ++i)
                o1[c.n + i] = -L[i];
        });
}

/* one full evaluation: what a task-space controller needs per step */
void add_full_evaluation(Chain &c, Timer &T, std::vector<QueryRow> &rows)
{
    double *Mo = c.out.data(), *bo = Mo + c.n * c.n;
    double *go = c.more.data(), *Po = go + c.n, *Jo = Po + c.nc * c.n, *jo = Jo + 3 * c.n;
    const int ib = T.add("full_evaluation/bridge", [&c, Mo, bo, go, Po, Jo, jo](int k) {
        c.set_q_bridge(k);
        tlbf_sb_mass_matrix(c.m, c.s, Mo, nullptr);
        tlbf_sb_coriolis(c.m, c.s, bo, nullptr);
        tlbf_sb_gravity(c.m, c.s, go, nullptr);
        tlbf_sb_constraint_jacobian(c.m, c.s, Po, nullptr);
        tlbf_sb_station_jacobian(c.m, c.s, c.body, c.st, Jo, jo, nullptr);
    });
    const int idd = T.add("full_evaluation/direct", [&c, bo, go, Po, Jo, jo](int k) {
        const int n = c.n, nc = c.nc;
        c.set_q_direct(k);
        c.sys->realize(*c.S, Stage::Velocity);
        c.matter->calcM(*c.S, c.Mw);
        c.copy_matrix(c.Mw);
        c.matter->calcResidualForceIgnoringConstraints(*c.S, Vector(), Vector_<SpatialVec>(),
                                                       Vector(), c.vw);
        for (int i = 0; i < n; ++i)
            bo[i] = c.vw[i];
        tlbf_sb_cxx::gravity_forces(c.m, *c.S, c.F);
        c.matter->multiplyBySystemJacobianTranspose(*c.S, c.F, c.vw2);
        for (int i = 0; i < n; ++i)
            go[i] = -c.vw2[i];
        c.matter->calcG(*c.S, c.Mw);
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < nc; ++i)
                Po[i + nc * j] = c.Mw(i, j);
        c.matter->calcStationJacobian(*c.S, MobilizedBodyIndex(c.body), c.stv, c.Mw);
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < 3; ++i)
                Jo[i + 3 * j] = c.Mw(i, j);
        const Vec3 a =
            c.matter->calcBiasForStationJacobian(*c.S, MobilizedBodyIndex(c.body), c.stv);
        for (int i = 0; i < 3; ++i)
            jo[i] = a[i];
    });
    rows.push_back(QueryRow{"full (M, b, g, Phi, J)", "full_evaluation", ib, idd});
}

struct Refs {
    int acc, pos, vel, fb;
};

/* the record: every operation as a figure, ratios to its peer and to realize(Acceleration) */
void add_figures(tlbf_bench &b, Timer &T, const Refs &r, const std::vector<QueryRow> &rows,
                 tlbf_error &err)
{
    tlbf_bench_figure f = T.figure(r.acc, "realize_acceleration");
    check(tlbf_bench_add(&b, &f, &err), err, "record");
    const int others[3] = {r.pos, r.vel, r.fb};
    const char *names[3] = {"realize_position", "realize_velocity",
                            "realize_acceleration_function_based"};
    for (int i = 0; i < 3; ++i) {
        f = T.figure(others[i], names[i]);
        f.peer = "realize_acceleration";
        check(tlbf_bench_add(&b, &f, &err), err, "record");
    }
    for (const QueryRow &q : rows) {
        const std::string nb = q.id + "/bridge", nd = q.id + "/direct";
        f = T.figure(q.id_direct, nd.c_str());
        f.peer = "realize_acceleration";
        check(tlbf_bench_add(&b, &f, &err), err, "record");
        f = T.figure(q.ib, nb.c_str());
        f.peer = nd.c_str();
        check(tlbf_bench_add(&b, &f, &err), err, "record");
        check(tlbf_bench_add_ratio(&b, nb.c_str(), "realize_acceleration", &err), err, "record");
    }
}

double instr(const tlbf_bench &b, const tlbf_bench_figure &f)
{
    return b.mode == TLBF_BENCH_CALLGRIND ? f.callgrind_instructions : f.perf_instructions;
}

void print_table(tlbf_bench &b, Timer &T, const Refs &r, std::vector<QueryRow> &rows)
{
    const double ref = T.median(r.acc), refMin = T.minimum(r.acc);
    std::printf(
        "\nreference: Simbody realize(Acceleration) %.3f us (Position %.3f us, Velocity "
        "%.3f us); with Simbody's FunctionBased mobilizer instead of the bridge's: %.3f us\n",
        ref, T.median(r.pos), T.median(r.vel), T.median(r.fb));
    tlbf_bench_figure fa;
    tlbf_bench_find(&b, "realize_acceleration", &fa);
    char c0[32], c1[32], c2[32], c3[32];
    std::printf("instructions per call: perf %s; callgrind %s; realize(Acceleration) %s\n\n",
                b.perf_status, b.callgrind_status, tlbf_bench_fmt_count(c0, instr(b, fa)));
    std::printf("%-24s %12s %12s %14s %16s %20s %12s %10s %10s\n", "query", "bridge [us]",
                "direct [us]", "bridge/direct", "bridge/realizeA", "(minima: b/d, b/rA)",
                "bridge ins", "ins b/d", "ins b/rA");
    double worst = 0;
    for (QueryRow &q : rows) {
        q.bridge = T.median(q.ib);
        q.direct = T.median(q.id_direct);
        q.bridge_min = T.minimum(q.ib);
        q.direct_min = T.minimum(q.id_direct);
        worst = std::max(worst, q.bridge / q.direct);
        tlbf_bench_figure fb, fd;
        tlbf_bench_find(&b, (q.id + "/bridge").c_str(), &fb);
        tlbf_bench_find(&b, (q.id + "/direct").c_str(), &fd);
        std::printf("%-24s %12.3f %12.3f %14.3f %16.3f %10.3f %9.3f %12s %10s %10s\n",
                    q.name.c_str(), q.bridge, q.direct, q.bridge / q.direct, q.bridge / ref,
                    q.bridge_min / q.direct_min, q.bridge_min / refMin,
                    tlbf_bench_fmt_count(c1, instr(b, fb)),
                    tlbf_bench_fmt_ratio(c2, instr(b, fb) / instr(b, fd)),
                    tlbf_bench_fmt_ratio(c3, instr(b, fb) / instr(b, fa)));
    }
    std::printf("\nworst bridge/direct overhead: %.3f (aim <= 1.2)\n", worst);
}

/* the CSV of the earlier rounds, beside the JSON record */
void write_csv(const Options &o, Timer &T, const Refs &r, const std::vector<QueryRow> &rows)
{
    const std::string csv = o.out + "/bench_dynamics.csv";
    FILE *f = std::fopen(csv.c_str(), "w");
    if (!f) {
        std::fprintf(stderr, "bench_dynamics: error: cannot write %s (does the folder exist?)\n",
                     csv.c_str());
        std::exit(1);
    }
    const double ref = T.median(r.acc), refMin = T.minimum(r.acc), refFB = T.median(r.fb);
    std::fprintf(f,
                 "query,bridge_us,direct_us,bridge_over_direct,bridge_over_realize_acc,"
                 "bridge_min_us,direct_min_us\n");
    std::fprintf(f, "realize(Acceleration),%.6f,%.6f,1,1,%.6f,%.6f\n", ref, ref, refMin, refMin);
    std::fprintf(f, "realize(Acceleration) FunctionBased,%.6f,%.6f,1,%.6f,,\n", refFB, refFB,
                 refFB / ref);
    for (const QueryRow &q : rows)
        std::fprintf(f, "%s,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n", q.name.c_str(), q.bridge, q.direct,
                     q.bridge / q.direct, q.bridge / ref, q.bridge_min, q.direct_min);
    std::fclose(f);
}

Options parse(int argc, char **argv)
{
    Options o;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--out") && i + 1 < argc)
            o.out = argv[++i];
        else if (!std::strcmp(argv[i], "--batches") && i + 1 < argc)
            o.batches = std::max(3, std::atoi(argv[++i]));
        else if (!std::strcmp(argv[i], "--reps") && i + 1 < argc)
            o.reps = std::max(1, std::atoi(argv[++i]));
        else if (!std::strcmp(argv[i], "--quick"))
            o.quick = 1;
        else if (!std::strcmp(argv[i], "--callgrind"))
            o.callgrind = 1;
        else if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
            std::printf("usage: bench_dynamics [--out DIR] [--batches N] [--reps N] [--quick] "
                        "[--callgrind]\n"
                        "Times the Simbody bridge's dynamics queries on a 13-coordinate coupled\n"
                        "chain against Simbody's realize(Acceleration) and direct Simbody calls,\n"
                        "with instructions per call (docs/benchmarks.md).\n");
            std::exit(0);
        } else {
            std::fprintf(stderr, "bench_dynamics: error: unknown argument '%s' (try --help)\n",
                         argv[i]);
            std::exit(2);
        }
    }
    return o;
}

} // namespace

int main(int argc, char **argv)
{
    Options o = parse(argc, argv);
    /* one thread: OpenBLAS's spinning workers would make callgrind's counts vary */
    openblas_set_num_threads(1);
    tlbf_error err{};
    tlbf_bench b;
    check(tlbf_bench_open(&b, "bench_dynamics", tlbf_bench_mode_select(o.callgrind, o.quick), &err),
          err, "record");
    if (b.mode == TLBF_BENCH_CALLGRIND)
        o.batches = 1; /* one fixed batch of R calls per operation */
    else if (b.mode == TLBF_BENCH_QUICK)
        o.batches = 3, o.reps = 5;
    Chain c;
    c.build(err);
    const int B = o.batches, R = o.reps;
    std::printf("bench_dynamics: chain with nq = nu = %d, %d coupling rows; %d batches x %d "
                "calls, medians\n",
                c.n, c.nc, B, R);

    /* the peer: Simbody's realize(Acceleration) after a q change */
    Timer T;
    T.bench = &b;
    Refs r;
    r.acc = T.add("realize_acceleration", [&c](int k) {
        c.set_q_direct(k);
        c.sys->realize(*c.S, Stage::Acceleration);
    });
    r.pos = T.add("realize_position", [&c](int k) {
        c.set_q_direct(k);
        c.sys->realize(*c.S, Stage::Position);
    });
    r.vel = T.add("realize_velocity", [&c](int k) {
        c.set_q_direct(k);
        c.sys->realize(*c.S, Stage::Velocity);
    });
    std::vector<QueryRow> rows;
    add_single_queries(c, T, rows);
    add_full_evaluation(c, T, rows);

    /* the same chain with Simbody's own FunctionBased mobilizer */
    tlbf_sb_model *mfb = nullptr;
    check(bm_build_chain13_ex(5, 1, &mfb, &err), err, "FunctionBased chain");
    tlbf_sb_state *sfb = nullptr;
    check(tlbf_sb_state_create(mfb, &sfb, &err), err, "state");
    check(tlbf_sb_set_u(mfb, sfb, c.ua, &err), err, "u");
    State &Sfb = tlbf_sb_cxx::state(sfb);
    const MultibodySystem &sysfb = tlbf_sb_cxx::system(mfb);
    r.fb = T.add("realize_acceleration_function_based", [&](int k) {
        Vector &Q = Sfb.updQ();
        for (int i = 0; i < c.n; ++i)
            Q[tlbf_sb_cxx::q_index(mfb, i)] = c.qa[k & 1][i];
        sysfb.realize(Sfb, Stage::Acceleration);
    });

    check(T.run(B, R, &err), err, "measuring");
    add_figures(b, T, r, rows, err);
    print_table(b, T, r, rows);
    json_t *par = tlbf_bench_parameters(&b);
    json_object_set_new(par, "nq", json_integer(c.n));
    json_object_set_new(par, "nconstraints", json_integer(c.nc));
    json_object_set_new(par, "batches", json_integer(B));
    json_object_set_new(par, "reps", json_integer(R));
    const std::string dir = o.out.empty() ? "." : o.out;
    check(tlbf_bench_write(&b, dir.c_str(), &err), err, "record");
    if (!o.out.empty()) {
        write_csv(o, T, r, rows);
        std::printf("wrote %s/bench_dynamics.csv and %s/bench_dynamics.json\n", o.out.c_str(),
                    o.out.c_str());
    } else
        std::printf("wrote ./bench_dynamics.json\n");
    tlbf_bench_close(&b);
    tlbf_sb_state_free(sfb);
    tlbf_sb_model_free(mfb);
    tlbf_sb_state_free(c.s);
    tlbf_sb_model_free(c.m);
    return 0;
}
