/* bench_system_queries - the cost of tlbf_system's order permutation: each
 * query through tlbf_system (system order, index maps, per-state scratch)
 * against the same query on the bridge directly (Simbody's order), on the
 * same state, in the same run. A 13-coordinate chain with 6 linear couplings
 * (the shoulder's sizes), described in reverse tree order so every query
 * really permutes. Prints a table of microseconds and instructions per call
 * and their ratios; writes OUT/bench_system_queries.json (docs/benchmarks.md).
 *
 *   bench_system_queries [--out DIR] [--batches N] [--calls N] [--quick] [--callgrind]
 *
 * Timing: N batches of `calls` calls per query and side, system and bridge
 * alternating inside each batch, so that load hits both alike; figures are
 * medians over batches. Callgrind mode: one batch per query and side, each
 * dumped as its own region. The configurations are a fixed function of the
 * call index, so every run executes the same instructions. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tlbf_bench.h"
#include "tlbf_dynamics.h"
#include "tlbf_model.h"

#include <cblas.h>

#define N 13
#define NC 6

static int build(tlbf_model_desc *d, tlbf_error *err)
{
    if (tlbf_model_desc_init(d, "bench_chain", err)) return -1;
    d->gravity[1] = -9.81;
    int body[N + 1] = {0};
    char name[32];
    /* bodies listed deepest first */
    for (int k = N; k >= 1; --k) {
        snprintf(name, sizeof name, "b%d", k);
        body[k] = tlbf_model_add_body(d, name, err);
        d->bodies[body[k]].mass = 1.0 + 0.1 * k;
        d->bodies[body[k]].mass_center[1] = -0.1;
        d->bodies[body[k]].inertia[0] = d->bodies[body[k]].inertia[2] = 0.01;
        d->bodies[body[k]].inertia[1] = 0.004;
    }
    for (int k = N; k >= 1; --k) {
        snprintf(name, sizeof name, "j%d", k);
        int j =
            tlbf_model_add_joint(d, name, TLBF_JOINT_PIN, k == 1 ? 0 : body[k - 1], body[k], err);
        d->joints[j].in_parent.translation[1] = k == 1 ? 0 : -0.2;
        d->joints[j].in_parent.rotation_xyz[k % 2] = 0.5;
        snprintf(name, sizeof name, "q%d", k);
        tlbf_model_add_coordinate(d, name, j, TLBF_MOTION_ROTATIONAL, err);
    }
    for (int c = 0; c < NC; ++c) {
        snprintf(name, sizeof name, "c%d", c);
        int ci = tlbf_model_add_coupling(d, name, err);
        d->couplings[ci].dependent = c; /* q13 .. q8 depend on q1 */
        d->couplings[ci].n_independent = 1;
        d->couplings[ci].independent[0] = N - 1;
        double s = 0.1 + 0.05 * c;
        if (tlbf_function_make_linear(&d->couplings[ci].function, 1, &s, 0.0, err)) return -1;
    }
    return 0;
}

#define NQUERY 6
static const char *const query_names[NQUERY] = {"mass matrix",      "coriolis b",
                                                "gravity g",        "constraint Jacobian",
                                                "forward dynamics", "station Jacobian"};
static const char *const query_ids[NQUERY] = {"mass_matrix",      "coriolis",
                                              "gravity",          "constraint_jacobian",
                                              "forward_dynamics", "station_jacobian"};

typedef struct bench_ctx {
    tlbf_system *sys;
    tlbf_state *st;
    const tlbf_sb_model *sb;
    tlbf_sb_state *ss;
    double M[N * N], v[N], w[N], Phi[NC * N], lam[NC], J[3 * N], q[N], u[N], tau[N];
} bench_ctx;

/* `calls` calls of query r on one side (0: tlbf_system, 1: the bridge), each
 * after set_q + set_u of configuration k */
static int run_calls(bench_ctx *c, int r, int side, int calls, tlbf_error *err)
{
    static const double stn[3] = {0, -0.1, 0};
    int rc = 0;
    for (int k = 0; k < calls && !rc; ++k) {
        for (int i = 0; i < N; ++i)
            c->q[i] = 0.3 * sin(0.01 * k + i);
        if (side == 0) {
            rc |= tlbf_state_set_q(c->sys, c->st, c->q, err) |
                tlbf_state_set_u(c->sys, c->st, c->u, err);
            switch (r) {
            case 0: rc |= tlbf_mass_matrix(c->sys, c->st, c->M, err); break;
            case 1: rc |= tlbf_coriolis(c->sys, c->st, c->v, err); break;
            case 2: rc |= tlbf_gravity(c->sys, c->st, c->v, err); break;
            case 3: rc |= tlbf_constraint_jacobian(c->sys, c->st, c->Phi, err); break;
            case 4: rc |= tlbf_forward_dynamics(c->sys, c->st, c->tau, c->w, c->lam, err); break;
            default: rc |= tlbf_station_jacobian(c->sys, c->st, 1, stn, c->J, NULL, err); break;
            }
        } else {
            rc |= tlbf_sb_set_q(c->sb, c->ss, c->q, err) | tlbf_sb_set_u(c->sb, c->ss, c->u, err);
            switch (r) {
            case 0: rc |= tlbf_sb_mass_matrix(c->sb, c->ss, c->M, err); break;
            case 1: rc |= tlbf_sb_coriolis(c->sb, c->ss, c->v, err); break;
            case 2: rc |= tlbf_sb_gravity(c->sb, c->ss, c->v, err); break;
            case 3: rc |= tlbf_sb_constraint_jacobian(c->sb, c->ss, c->Phi, err); break;
            case 4: rc |= tlbf_sb_forward_dynamics(c->sb, c->ss, c->tau, c->w, c->lam, err); break;
            default: rc |= tlbf_sb_station_jacobian(c->sb, c->ss, 1, stn, c->J, NULL, err); break;
            }
        }
    }
    return rc;
}

typedef struct options {
    const char *out;
    int batches, calls, quick, callgrind;
} options;

static int parse(int argc, char **argv, options *o)
{
    o->out = ".";
    o->batches = 21;
    o->calls = 200;
    o->quick = o->callgrind = 0;
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--out") && i + 1 < argc)
            o->out = argv[++i];
        else if (!strcmp(argv[i], "--batches") && i + 1 < argc)
            o->batches = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--calls") && i + 1 < argc)
            o->calls = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--quick"))
            o->quick = 1;
        else if (!strcmp(argv[i], "--callgrind"))
            o->callgrind = 1;
        else {
            int help = !strcmp(argv[i], "--help");
            fprintf(help ? stdout : stderr,
                    "usage: bench_system_queries [--out DIR] [--batches N] [--calls N] [--quick] "
                    "[--callgrind]\n");
            return help ? 0 : 2;
        }
    }
    if (o->batches < 1 || o->calls < 1) {
        fprintf(stderr, "bench_system_queries: error: --batches and --calls must be >= 1\n");
        return 2;
    }
    return -1;
}

static int fail(const tlbf_error *err)
{
    fprintf(stderr, "bench_system_queries: error: %s\n", err->message);
    return 1;
}

/* measure every query on both sides into ser[2 * r + side] */
static int measure(tlbf_bench *b, bench_ctx *c, int batches, int calls, tlbf_bench_series *ser,
                   tlbf_error *err)
{
    for (int r = 0; r < NQUERY; ++r) {
        if (run_calls(c, r, 0, calls, err) || run_calls(c, r, 1, calls, err)) /* warm-up */
            return -1;
        for (int bt = 0; bt < batches; ++bt)
            for (int j = 0; j < 2; ++j) {
                const int side = (j + bt) & 1;
                tlbf_bench_mark m = tlbf_bench_start(b);
                int rc = run_calls(c, r, side, calls, err);
                tlbf_bench_sample x = tlbf_bench_stop(b, &m);
                if (rc) return rc;
                tlbf_bench_series_push(&ser[2 * r + side], &x, calls);
                if (b->mode == TLBF_BENCH_CALLGRIND) {
                    char region[96];
                    snprintf(region, sizeof region, "%s/%s", query_ids[r],
                             side ? "bridge" : "system");
                    tlbf_bench_series_callgrind(&ser[2 * r + side], tlbf_bench_dump(b, region),
                                                calls);
                }
            }
    }
    return 0;
}

int main(int argc, char **argv)
{
    options o;
    int prc = parse(argc, argv, &o);
    if (prc >= 0) return prc;
    /* one thread: OpenBLAS's spinning workers would make callgrind's counts vary */
    openblas_set_num_threads(1);
    tlbf_bench b;
    tlbf_error err = {0};
    if (tlbf_bench_open(&b, "bench_system_queries", tlbf_bench_mode_select(o.callgrind, o.quick),
                        &err))
        return fail(&err);
    if (b.mode == TLBF_BENCH_CALLGRIND)
        o.batches = 1; /* one fixed batch per region: a callgrind run of a few seconds */
    else if (b.mode == TLBF_BENCH_QUICK)
        o.batches = 3, o.calls = 20;
    tlbf_model_desc d;
    static bench_ctx c;
    if (build(&d, &err) || tlbf_system_build(&d, &c.sys, &err) ||
        tlbf_state_create(c.sys, &c.st, &err))
        return fail(&err);
    c.sb = tlbf_system_sb(c.sys);
    /* the bridge's own state for the peer measurement */
    if (tlbf_sb_state_create(c.sb, &c.ss, &err)) return fail(&err);
    for (int i = 0; i < N; ++i)
        c.u[i] = 0.1 * i, c.tau[i] = 0.5;
    tlbf_bench_series ser[2 * NQUERY];
    for (int i = 0; i < 2 * NQUERY; ++i)
        if (tlbf_bench_series_init(&ser[i], o.batches, &err)) return fail(&err);
    if (measure(&b, &c, o.batches, o.calls, ser, &err)) return fail(&err);
    json_t *par = tlbf_bench_parameters(&b);
    json_object_set_new(par, "n", json_integer(N));
    json_object_set_new(par, "nc", json_integer(NC));
    json_object_set_new(par, "batches", json_integer(o.batches));
    json_object_set_new(par, "calls_per_batch", json_integer(o.calls));

    printf("tlbf_system query vs the bridge's (n %d, m_C %d, %d batches x %d calls each, set_q + "
           "set_u + query)\n",
           N, NC, o.batches, o.calls);
    printf("instructions per call: perf %s; callgrind %s\n", b.perf_status, b.callgrind_status);
    printf("%-22s %12s %12s %8s %12s %12s %8s\n", "query", "system us", "bridge us", "ratio",
           "system ins", "bridge ins", "ins rat");
    for (int r = 0; r < NQUERY; ++r) {
        char nsys[96], nbr[96], c1[32], c2[32], c3[32];
        snprintf(nsys, sizeof nsys, "%s/system", query_ids[r]);
        snprintf(nbr, sizeof nbr, "%s/bridge", query_ids[r]);
        tlbf_bench_figure fs, fb;
        tlbf_bench_figure_init(&fb, nbr, "call");
        tlbf_bench_series_summary(&ser[2 * r + 1], &fb);
        tlbf_bench_figure_init(&fs, nsys, "call");
        tlbf_bench_series_summary(&ser[2 * r], &fs);
        fs.peer = nbr;
        if (tlbf_bench_add(&b, &fb, &err) || tlbf_bench_add(&b, &fs, &err)) return fail(&err);
        const int cg = b.mode == TLBF_BENCH_CALLGRIND;
        printf("%-22s %12.3f %12.3f %8.3f %12s %12s %8s\n", query_names[r], fs.median_us,
               fb.median_us, fs.time_ratio,
               tlbf_bench_fmt_count(c1, cg ? fs.callgrind_instructions : fs.perf_instructions),
               tlbf_bench_fmt_count(c2, cg ? fb.callgrind_instructions : fb.perf_instructions),
               tlbf_bench_fmt_ratio(c3, cg ? fs.callgrind_ratio : fs.perf_ratio));
    }
    if (tlbf_bench_write(&b, o.out, &err)) return fail(&err);
    printf("wrote %s/bench_system_queries.json\n", o.out);
    for (int i = 0; i < 2 * NQUERY; ++i)
        tlbf_bench_series_free(&ser[i]);
    tlbf_bench_close(&b);
    tlbf_sb_state_free(c.ss);
    tlbf_state_free(c.st);
    tlbf_system_free(c.sys);
    tlbf_model_desc_free(&d);
    return 0;
}
