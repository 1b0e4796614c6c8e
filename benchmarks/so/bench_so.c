/* bench_so.c - cost of static optimization per frame with each QP solver
 * (sphere, active-set, Ipopt) on the same model and motion in one run:
 * arm26 and OpenSim's tutorial motion (the reference data) by default.
 * Time and instructions per frame, see docs/benchmarks.md and
 * docs/static-optimization.md.
 *
 *   bench_so [--model FILE] [--motion FILE] [--lowpass HZ] [--no-physiology]
 *            [--reps N] [--out DIR] [--json FILE] [--quick] [--callgrind]
 *
 * A frame's figure is marginal: a whole run (tlbf_so_run: the motion's
 * processing, the workspaces, every frame) minus a run of its first frame
 * alone, over the frames between, so reading the motion and building the
 * workspaces do not count. Prints a table and writes DIR/bench_so.json. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_analysis.h"
#include "tlbf_bench.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef TLBF_SOURCE_DIR
#define TLBF_SOURCE_DIR "."
#endif

typedef struct options {
    const char *model, *motion, *out, *json;
    double lowpass;
    int physiology, reps, quick, callgrind;
} options;

enum { NSOLVERS = 3 };
static const tlbf_qp_solver solvers[NSOLVERS] = {TLBF_QP_ACTIVE_SET, TLBF_QP_SPHERE, TLBF_QP_IPOPT};

static int die(const tlbf_error *e)
{
    fprintf(stderr, "bench_so: error: %s\n", e->message);
    return 1;
}

/* One run of the frames in [t_from, t_to]; frames solved into *frames. */
static int run_once(const tlbf_system *sys, const tlbf_table *motion, tlbf_so_options *o,
                    double t_from, double t_to, int *frames, tlbf_error *err)
{
    o->t_from = t_from;
    o->t_to = t_to;
    tlbf_so_summary sum;
    int rc = tlbf_so_run(sys, motion, o, NULL, NULL, &sum, NULL, err);
    *frames = sum.n_frames;
    if (!rc && sum.n_not_optimal)
        fprintf(stderr, "bench_so: note: %s: %d frames not certified optimal\n",
                tlbf_qp_solver_name(o->solver), sum.n_not_optimal);
    return rc;
}

/* reps marginal samples of one solver into ser */
static int measure(const tlbf_system *sys, const tlbf_table *motion, tlbf_so_options *o,
                   tlbf_bench *b, int reps, tlbf_bench_series *ser, int *frames, tlbf_error *err)
{
    const double t0 = motion->time[0];
    char region[96];
    for (int r = 0; r < reps; ++r) {
        int one = 0, all = 0;
        tlbf_bench_mark m = tlbf_bench_start(b);
        int rc = run_once(sys, motion, o, -INFINITY, t0, &one, err);
        tlbf_bench_sample x0 = tlbf_bench_stop(b, &m);
        snprintf(region, sizeof region, "so/%s/first", tlbf_qp_solver_name(o->solver));
        double cg0 = b->mode == TLBF_BENCH_CALLGRIND ? tlbf_bench_dump(b, region) : NAN;
        if (!rc) {
            m = tlbf_bench_start(b);
            rc = run_once(sys, motion, o, -INFINITY, INFINITY, &all, err);
        }
        tlbf_bench_sample x = tlbf_bench_stop(b, &m);
        if (rc) return rc;
        const long span = all - one;
        if (span < 1)
            return tlbf_error_set(err, TLBF_EINVAL, "the motion has %d frames: at least 2 needed",
                                  all);
        x.us = (x.us - x0.us) / (double)span;
        x.instructions = (x.instructions - x0.instructions) / (double)span;
        tlbf_bench_series_push(ser, &x, 1);
        if (b->mode == TLBF_BENCH_CALLGRIND) {
            snprintf(region, sizeof region, "so/%s", tlbf_qp_solver_name(o->solver));
            tlbf_bench_series_callgrind(ser, (tlbf_bench_dump(b, region) - cg0) / (double)span, 1);
        }
        *frames = all;
    }
    return TLBF_OK;
}

static void print_row(const tlbf_bench *b, const tlbf_bench_figure *f)
{
    char ins[32], ratio[32];
    const int cg = b->mode == TLBF_BENCH_CALLGRIND;
    printf("  %-12s %10.1f %10.1f %14s %8.2f %10s\n", strrchr(f->name, '/') + 1, f->median_us,
           f->p95_us,
           tlbf_bench_fmt_count(ins, cg ? f->callgrind_instructions : f->perf_instructions),
           f->time_ratio, tlbf_bench_fmt_ratio(ratio, cg ? f->callgrind_ratio : f->perf_ratio));
}

static int bench(const tlbf_system *sys, const tlbf_table *motion, const options *o, tlbf_bench *b,
                 tlbf_error *err)
{
    tlbf_so_options so;
    tlbf_so_options_default(&so);
    so.lowpass_hz = o->lowpass;
    so.physiology = o->physiology;
    tlbf_bench_figure fig[NSOLVERS];
    int frames = 0;
    for (int s = 0; s < NSOLVERS; ++s) {
        tlbf_bench_series ser;
        int rc = tlbf_bench_series_init(&ser, o->reps, err);
        so.solver = solvers[s];
        if (!rc) rc = measure(sys, motion, &so, b, o->reps, &ser, &frames, err);
        if (rc) {
            tlbf_bench_series_free(&ser);
            return rc;
        }
        static char names[NSOLVERS][64];
        snprintf(names[s], sizeof names[s], "so/%s", tlbf_qp_solver_name(solvers[s]));
        tlbf_bench_figure_init(&fig[s], names[s], "frame");
        fig[s].ops = 1;
        fig[s].peer = s ? "so/active-set" : NULL;
        tlbf_bench_series_summary(&ser, &fig[s]);
        tlbf_bench_series_free(&ser);
        if ((rc = tlbf_bench_add(b, &fig[s], err))) return rc;
    }
    if (tlbf_bench_add_ratio(b, "so/ipopt", "so/sphere", err)) return err->code;
    tlbf_bench_figure ip;
    tlbf_bench_find(b, "so/ipopt", &ip);
    const int cg = b->mode == TLBF_BENCH_CALLGRIND;
    printf("static optimization, %s on %s, %d frames (%s), marginal per frame, %d "
           "repetitions\ninstructions: %s\n\n",
           o->model, o->motion, frames, o->physiology ? "physiology" : "no physiology", o->reps,
           cg ? b->callgrind_status : b->perf_status);
    printf("  %-12s %10s %10s %14s %8s %10s\n", "solver", "median us", "p95 us", "instructions",
           "t/as", "ins/as");
    for (int s = 0; s < NSOLVERS; ++s)
        print_row(b, &fig[s]);
    const double t_ratio = fig[2].median_us / fig[1].median_us;
    const double i_ratio = cg ? fig[2].callgrind_instructions / fig[1].callgrind_instructions
                              : fig[2].perf_instructions / fig[1].perf_instructions;
    char r[32];
    printf("\n  Ipopt / sphere: time %.1f, instructions %s (aim: >= 50)\n", t_ratio,
           tlbf_bench_fmt_ratio(r, i_ratio));
    printf("  sphere / active-set: time %.2f, instructions %s (aim: <= 2)\n", fig[1].time_ratio,
           tlbf_bench_fmt_ratio(r, cg ? fig[1].callgrind_ratio : fig[1].perf_ratio));
    return TLBF_OK;
}

static int parse(int argc, char **argv, options *o)
{
    static char model[4096], motion[4096];
    snprintf(model, sizeof model, "%s/../shared/data/arm26/arm26.osim", TLBF_SOURCE_DIR);
    snprintf(motion, sizeof motion,
             "%s/../shared/data/arm26/reference_results_opensim-models/InverseKinematics/"
             "arm26_InverseKinematics.mot",
             TLBF_SOURCE_DIR);
    *o = (options){model, motion, ".", NULL, 6.0, 1, 5, 0, 0};
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--model") && i + 1 < argc)
            o->model = argv[++i];
        else if (!strcmp(argv[i], "--motion") && i + 1 < argc)
            o->motion = argv[++i];
        else if (!strcmp(argv[i], "--lowpass") && i + 1 < argc)
            o->lowpass = atof(argv[++i]);
        else if (!strcmp(argv[i], "--no-physiology"))
            o->physiology = 0;
        else if (!strcmp(argv[i], "--reps") && i + 1 < argc)
            o->reps = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--out") && i + 1 < argc)
            o->out = argv[++i];
        else if (!strcmp(argv[i], "--json") && i + 1 < argc)
            o->json = argv[++i];
        else if (!strcmp(argv[i], "--quick"))
            o->quick = 1;
        else if (!strcmp(argv[i], "--callgrind"))
            o->callgrind = 1;
        else {
            printf("usage: bench_so [--model FILE] [--motion FILE] [--lowpass HZ] "
                   "[--no-physiology]\n"
                   "                [--reps N] [--out DIR] [--json FILE] [--quick] "
                   "[--callgrind]\n");
            return strcmp(argv[i], "--help") ? 2 : 0;
        }
    }
    if (o->reps < 1) {
        fprintf(stderr, "bench_so: error: --reps must be >= 1\n");
        return 2;
    }
    return -1;
}

int main(int argc, char **argv)
{
    options o;
    int prc = parse(argc, argv, &o);
    if (prc >= 0) return prc;
    tlbf_error err;
    tlbf_error_clear(&err);
    tlbf_bench b;
    if (tlbf_bench_open(&b, "bench_so", tlbf_bench_mode_select(o.callgrind, o.quick), &err))
        return die(&err);
    if (b.mode != TLBF_BENCH_TIMING) o.reps = 1;
    tlbf_model_desc d;
    tlbf_system *sys = NULL;
    tlbf_table motion;
    if (tlbf_model_read(o.model, NULL, NULL, &d, NULL, &err) || tlbf_system_build(&d, &sys, &err) ||
        tlbf_table_read(o.motion, &motion, &err))
        return die(&err);
    json_t *par = tlbf_bench_parameters(&b);
    json_object_set_new(par, "model", json_string(o.model));
    json_object_set_new(par, "motion", json_string(o.motion));
    json_object_set_new(par, "lowpass_hz", json_real(o.lowpass));
    json_object_set_new(par, "physiology", json_boolean(o.physiology));
    json_object_set_new(par, "repetitions", json_integer(o.reps));
    int rc = bench(sys, &motion, &o, &b, &err);
    if (!rc)
        rc = o.json ? tlbf_bench_write_file(&b, o.json, &err) : tlbf_bench_write(&b, o.out, &err);
    tlbf_table_free(&motion);
    tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
    tlbf_bench_close(&b);
    return rc ? die(&err) : 0;
}
