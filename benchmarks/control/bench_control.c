/* bench_control.c - cost of one task-control evaluation on the shipped
 * 13-coordinate shoulder (all quantities of docs/control.md and the law),
 * as a ratio to Simbody's realize(Acceleration) on the same model in the
 * same run, and the cost of the Fig. 7 closed-loop simulation per simulated
 * second (real-time factor; realize(Acceleration)-equivalents per simulated
 * second). Time and instructions per operation, see docs/benchmarks.md.
 *
 *   bench_control [--model FILE] [--scenario FILE] [--iterations N] [--reps N]
 *                 [--out DIR] [--json FILE] [--quick] [--callgrind]
 *
 * Prints a table and writes DIR/bench_control.json (default: the current
 * folder; --json FILE names the file instead). Callgrind mode: one region of
 * 200 calls per quantity, one Fig. 7 run per variant, no accuracy sweep. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_bench.h"
#include "tlbf_control.h"
#include "tlbf_dynamics.h"

#include <cblas.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct options {
    const char *model, *scen, *out, *json;
    long iters;
    int reps, quick, callgrind;
} options;

typedef struct ctx {
    tlbf_system *sys;
    tlbf_state *st;
    tlbf_model_desc d;
    tlbf_task task;
    tlbf_task_stack stack;
    tlbf_control *ctl;
    tlbf_control_buffers buf;
    const tlbf_sb_model *sb;
    tlbf_sb_state *sbs;
    int n, mc, np;
    double *q, *u, *q2, *qsb, *usb;
    double fstar[3];
    long flip;
    int rc;
    tlbf_error err;
} ctx;

static int die(const tlbf_error *e)
{
    fprintf(stderr, "bench_control: error: %s\n", e->message);
    return 1;
}

/* Each measured call first writes q (a 1e-12 rad alternation), which
 * invalidates every cached stage, as a new integrator stage does. */
static void touch_state(ctx *c)
{
    c->q2[c->task.coords[0]] = c->q[c->task.coords[0]] + ((c->flip++ & 1) ? 1e-12 : 0.0);
    c->rc |= tlbf_state_set_q(c->sys, c->st, c->q2, &c->err);
}

static void touch_sb(ctx *c)
{
    c->qsb[0] = c->q[0] + ((c->flip++ & 1) ? 1e-12 : 0.0);
    c->rc |= tlbf_sb_set_q(c->sb, c->sbs, c->qsb, &c->err);
}

/* a mid-motion state of the Fig. 7 run: angles and speeds away from zero */
static int set_state(ctx *c, const char *model)
{
    const char *names[3] = {"elv_angle", "shoulder_elv", "shoulder_rot"};
    tlbf_task t = {TLBF_TASK_COORDINATES, "humeral_pointing", 3, {0}, 0, {0, 0, 0}};
    c->task = t;
    for (int i = 0; i < 3; ++i) {
        c->task.coords[i] = tlbf_system_find_coordinate(c->sys, names[i]);
        if (c->task.coords[i] < 0)
            return tlbf_error_set(&c->err, TLBF_EINVAL, "coordinate %s not in %s", names[i], model);
    }
    c->stack.n_tasks = 1;
    c->stack.tasks = &c->task;
    c->stack.k = 3;
    const size_t n = (size_t)c->n;
    c->q = calloc(n, sizeof(double));
    c->u = calloc(n, sizeof(double));
    c->q2 = calloc(n, sizeof(double));
    if (!c->q || !c->u || !c->q2) return tlbf_error_set(&c->err, TLBF_ENOMEM, "out of memory");
    tlbf_state_get_q(c->sys, c->st, c->q);
    const double qv[3] = {0.55, 0.85, -0.2}, uv[3] = {1.2, 1.6, -0.9};
    for (int i = 0; i < 3; ++i) {
        c->q[c->task.coords[i]] = qv[i];
        c->u[c->task.coords[i]] = uv[i];
    }
    if (tlbf_state_set_q(c->sys, c->st, c->q, &c->err) ||
        tlbf_state_set_u(c->sys, c->st, c->u, &c->err) ||
        tlbf_state_assemble(c->sys, c->st, &c->err))
        return -1;
    tlbf_state_get_q(c->sys, c->st, c->q);
    tlbf_state_get_u(c->sys, c->st, c->u);
    memcpy(c->q2, c->q, n * sizeof(double));
    return 0;
}

static int setup(ctx *c, const char *model)
{
    tlbf_notes notes = {0};
    if (tlbf_model_read(model, "constrained", NULL, &c->d, &notes, &c->err)) return -1;
    tlbf_notes_free(&notes);
    if (tlbf_system_build(&c->d, &c->sys, &c->err) || tlbf_state_create(c->sys, &c->st, &c->err))
        return -1;
    c->n = tlbf_system_n(c->sys);
    c->mc = tlbf_system_nc(c->sys);
    if (set_state(c, model)) return -1;
    int pidx[16];
    const char *pnames[6] = {"sternoclavicular_r2",  "sternoclavicular_r3",  "acromioclavicular_r1",
                             "acromioclavicular_r2", "acromioclavicular_r3", "shoulder1_r2"};
    for (int i = 0; i < 6; ++i) {
        int k = tlbf_system_find_coordinate(c->sys, pnames[i]);
        if (k >= 0) pidx[c->np++] = k;
    }
    if (tlbf_control_alloc(c->n, c->mc, 3, &c->ctl, &c->err) ||
        tlbf_control_set_passive(c->ctl, c->np, pidx, &c->err) ||
        tlbf_control_buffers_alloc(c->sys, &c->stack, &c->buf, &c->err))
        return -1;
    c->fstar[0] = 10, c->fstar[1] = -5, c->fstar[2] = 3;
    /* the bridge state for Simbody's own realize(Acceleration), same configuration */
    c->sb = tlbf_system_sb(c->sys);
    if (tlbf_sb_state_create(c->sb, &c->sbs, &c->err)) return -1;
    int nsb = tlbf_sb_nq(c->sb);
    c->qsb = calloc((size_t)nsb + 1, sizeof(double));
    c->usb = calloc((size_t)nsb + 1, sizeof(double));
    if (!c->qsb || !c->usb) return tlbf_error_set(&c->err, TLBF_ENOMEM, "out of memory");
    /* system and bridge orders coincide for a model whose coordinates are in tree order (the
     * shoulder); the cost of realize() does not depend on the values anyway */
    for (int i = 0; i < c->n && i < nsb; ++i) {
        c->qsb[i] = c->q[i];
        c->usb[i] = c->u[i];
    }
    return tlbf_sb_set_q(c->sb, c->sbs, c->qsb, &c->err) ||
        tlbf_sb_set_u(c->sb, c->sbs, c->usb, &c->err);
}

/* the measured operations, one call each */
enum {
    Q_TOUCH,
    Q_TOUCH_SB,
    Q_REALIZE,
    Q_FULL,
    Q_QUERIES,
    Q_M,
    Q_B,
    Q_G,
    Q_PHI,
    Q_PHIDOT,
    Q_TASK,
    Q_ALGEBRA,
    Q_LAW,
    NQ
};
static const char *const q_ids[NQ] = {"state_write",
                                      "bridge_state_write",
                                      "realize_acceleration_gross",
                                      "control_evaluation_gross",
                                      "queries",
                                      "mass_matrix",
                                      "coriolis",
                                      "gravity",
                                      "constraint_jacobian",
                                      "constraint_bias",
                                      "task_stack",
                                      "algebra",
                                      "law"};

static void task_eval(ctx *c)
{
    tlbf_control_buffers *b = &c->buf;
    c->rc |= tlbf_task_stack_eval(c->sys, c->st, &c->stack, b->x, b->xdot, b->J, b->Jdot_u, b->R,
                                  b->work, &c->err);
}

static void op(ctx *c, int which)
{
    tlbf_control_buffers *b = &c->buf;
    switch (which) {
    case Q_TOUCH: touch_state(c); break;
    case Q_TOUCH_SB: touch_sb(c); break;
    case Q_REALIZE:
        touch_sb(c);
        c->rc |= tlbf_sb_realize_acceleration(c->sb, c->sbs, &c->err);
        break;
    case Q_FULL:
        touch_state(c);
        c->rc |= tlbf_control_eval(c->sys, c->st, &c->stack, b, c->ctl, &c->err);
        c->rc |= tlbf_control_law(c->ctl, c->fstar, NULL, NULL, NULL, NULL, &c->err);
        break;
    case Q_QUERIES:
        touch_state(c);
        c->rc |= tlbf_mass_matrix(c->sys, c->st, b->M, &c->err);
        c->rc |= tlbf_coriolis(c->sys, c->st, b->b, &c->err);
        c->rc |= tlbf_gravity(c->sys, c->st, b->g, &c->err);
        if (!b->phi_constant) {
            c->rc |= tlbf_constraint_jacobian(c->sys, c->st, b->Phi, &c->err);
            c->rc |= tlbf_constraint_bias(c->sys, c->st, b->Phidot_u, &c->err);
        }
        task_eval(c);
        break;
    case Q_M:
        touch_state(c);
        c->rc |= tlbf_mass_matrix(c->sys, c->st, b->M, &c->err);
        break;
    case Q_B:
        touch_state(c);
        c->rc |= tlbf_coriolis(c->sys, c->st, b->b, &c->err);
        break;
    case Q_G:
        touch_state(c);
        c->rc |= tlbf_gravity(c->sys, c->st, b->g, &c->err);
        break;
    case Q_PHI:
        touch_state(c);
        c->rc |= tlbf_constraint_jacobian(c->sys, c->st, b->Phi, &c->err);
        break;
    case Q_PHIDOT:
        touch_state(c);
        c->rc |= tlbf_constraint_bias(c->sys, c->st, b->Phidot_u, &c->err);
        break;
    case Q_TASK:
        touch_state(c);
        task_eval(c);
        break;
    case Q_ALGEBRA:
        c->rc |= tlbf_control_compute(c->ctl, b->M, b->b, b->g, b->Phi, b->Phidot_u, b->J,
                                      b->Jdot_u, &c->err);
        break;
    default: c->rc |= tlbf_control_law(c->ctl, c->fstar, NULL, NULL, NULL, NULL, &c->err); break;
    }
}

/* reps regions of iters calls per quantity, quantities in rotating order per
 * repetition so that load drifts hit them alike */
static int measure(ctx *c, tlbf_bench *b, int reps, long iters, tlbf_bench_series *ser)
{
    for (int w = 0; w < NQ; ++w) /* warm-up */
        for (long i = 0; i < iters / 10 + 1; ++i)
            op(c, w);
    for (int r = 0; r < reps; ++r)
        for (int j = 0; j < NQ; ++j) {
            const int w = (j + r) % NQ;
            tlbf_bench_mark m = tlbf_bench_start(b);
            for (long i = 0; i < iters; ++i)
                op(c, w);
            tlbf_bench_sample x = tlbf_bench_stop(b, &m);
            tlbf_bench_series_push(&ser[w], &x, iters);
            if (b->mode == TLBF_BENCH_CALLGRIND)
                tlbf_bench_series_callgrind(&ser[w], tlbf_bench_dump(b, q_ids[w]), iters);
        }
    return c->rc ? -1 : 0;
}

/* gross minus the state write, for every per-operation number */
static void net_of(tlbf_bench_figure *f, const tlbf_bench_figure *touch)
{
    f->median_us -= touch->median_us;
    f->p95_us -= touch->median_us;
    f->perf_instructions -= touch->perf_instructions;
    f->callgrind_instructions -= touch->callgrind_instructions;
}

static double ins(const tlbf_bench *b, const tlbf_bench_figure *f)
{
    return b->mode == TLBF_BENCH_CALLGRIND ? f->callgrind_instructions : f->perf_instructions;
}

static double ins_ratio(const tlbf_bench *b, const tlbf_bench_figure *f)
{
    return b->mode == TLBF_BENCH_CALLGRIND ? f->callgrind_ratio : f->perf_ratio;
}

static void print_row(const tlbf_bench *b, const char *label, const tlbf_bench_figure *f)
{
    char c1[32];
    printf("  %-58s %9.2f us %12s\n", label, f->median_us, tlbf_bench_fmt_count(c1, ins(b, f)));
}

static int report_queries(ctx *c, tlbf_bench *b, tlbf_bench_series *ser, int reps, long iters,
                          const char *model)
{
    tlbf_bench_figure f[NQ], real, full, alg_law;
    for (int w = 0; w < NQ; ++w) {
        tlbf_bench_figure_init(&f[w], q_ids[w], "call");
        tlbf_bench_series_summary(&ser[w], &f[w]);
    }
    /* the two headline figures, net of the q write */
    real = f[Q_REALIZE];
    real.name = "realize_acceleration";
    net_of(&real, &f[Q_TOUCH_SB]);
    full = f[Q_FULL];
    full.name = "control_evaluation";
    net_of(&full, &f[Q_TOUCH]);
    if (tlbf_bench_add(b, &real, &c->err)) return -1;
    full.peer = "realize_acceleration";
    for (int w = 0; w < NQ; ++w) {
        if (w >= Q_QUERIES) f[w].peer = "realize_acceleration";
        if (tlbf_bench_add(b, &f[w], &c->err)) return -1;
    }
    alg_law = f[Q_ALGEBRA];
    alg_law.name = "algebra_plus_law";
    alg_law.median_us += f[Q_LAW].median_us;
    alg_law.p95_us += f[Q_LAW].p95_us;
    alg_law.perf_instructions += f[Q_LAW].perf_instructions;
    alg_law.callgrind_instructions += f[Q_LAW].callgrind_instructions;
    alg_law.time_ratio = alg_law.perf_ratio = alg_law.callgrind_ratio = NAN;
    if (tlbf_bench_add(b, &full, &c->err) || tlbf_bench_add(b, &alg_law, &c->err)) return -1;

    printf("Task-level control on %s (constrained: n = %d, m_C = %d, k = 3, n_p = %d)\n", model,
           c->n, c->mc, c->np);
    printf("median of %d x %ld calls per quantity, per call (state write subtracted where noted);\n"
           "instructions per call: perf %s; callgrind %s\n\n",
           reps, iters, b->perf_status, b->callgrind_status);
    printf("  %-58s %12s %12s\n", "", "time", "instructions");
    print_row(b, "Simbody realize(Acceleration) (net of the q write)", &real);
    print_row(b, "control evaluation: queries + algebra + law (net)", &full);
    print_row(b,
              c->buf.phi_constant ? "  queries M, b, g, J, Jdot u (Phi constant: reused)"
                                  : "  queries M, b, g, Phi, Phidot u, J, Jdot u",
              &f[Q_QUERIES]);
    printf("  %-58s %9.2f / %.2f / %.2f / %.2f / %.2f / %.2f us\n",
           "    each alone after a q write: M / b / g / Phi / Phidot u / task", f[Q_M].median_us,
           f[Q_B].median_us, f[Q_G].median_us, f[Q_PHI].median_us, f[Q_PHIDOT].median_us,
           f[Q_TASK].median_us);
    print_row(b, "  algebra (MATH 2-4, all quantities)", &f[Q_ALGEBRA]);
    print_row(b, "  law (39)-(41) with the passive solve", &f[Q_LAW]);
    print_row(b, "  q write (tlbf_state_set_q)", &f[Q_TOUCH]);
    char r1[32], r2[32];
    printf("  %-58s %9.2f    %12s\n", "ratio control evaluation / realize(Acceleration)",
           full.time_ratio, tlbf_bench_fmt_ratio(r1, ins_ratio(b, &full)));
    printf("  %-58s %9.2f    %12s\n", "ratio algebra + law / realize(Acceleration)",
           alg_law.time_ratio, tlbf_bench_fmt_ratio(r2, ins_ratio(b, &alg_law)));
    printf("  %-58s %9s\n", "aim: control evaluation within 50 us",
           full.median_us <= 50 ? "met" : "NOT met");
    return 0;
}

/* One variant of the scenario, `runs` times; the last result stays in *res.
 * Time per simulated second is the driver's own wall clock (integration
 * only). Instructions per simulated second are marginal: those of the full
 * run minus those of a SHORT_S run, over the difference in simulated time,
 * so reading and building the model do not count. */
#define SHORT_S 0.01
static int run_variant(tlbf_scenario *sc, int v, int runs, tlbf_bench *b, tlbf_bench_series *ser,
                       tlbf_scenario_result *res, tlbf_error *err)
{
    char **keep = sc->variants;
    const int keepn = sc->n_variants;
    sc->variants = keep + v;
    sc->n_variants = 1;
    const double span = sc->duration - SHORT_S;
    char region[128];
    int rc = 0;
    memset(res, 0, sizeof *res);
    for (int r = 0; r < runs && !rc; ++r) {
        tlbf_scenario_result shortrun;
        tlbf_scenario_options so = {NULL, 1, SHORT_S};
        tlbf_bench_mark m = tlbf_bench_start(b);
        rc = tlbf_scenario_run(sc, &so, &shortrun, err);
        tlbf_bench_sample x0 = tlbf_bench_stop(b, &m);
        if (rc) break;
        tlbf_scenario_result_free(&shortrun);
        snprintf(region, sizeof region, "fig7/%s/short", keep[v] ? keep[v] : "default");
        double cg0 = b->mode == TLBF_BENCH_CALLGRIND ? tlbf_bench_dump(b, region) : NAN;
        tlbf_scenario_result_free(res);
        memset(res, 0, sizeof *res);
        so.duration = 0;
        m = tlbf_bench_start(b);
        rc = tlbf_scenario_run(sc, &so, res, err);
        tlbf_bench_sample x = tlbf_bench_stop(b, &m);
        if (rc) break;
        x.us = res->v[0].wall_seconds * 1e6 / sc->duration;
        x.instructions = (x.instructions - x0.instructions) / span;
        tlbf_bench_series_push(ser, &x, 1);
        if (b->mode == TLBF_BENCH_CALLGRIND) {
            snprintf(region, sizeof region, "fig7/%s", keep[v] ? keep[v] : "default");
            tlbf_bench_series_callgrind(ser, (tlbf_bench_dump(b, region) - cg0) / span, 1);
        }
    }
    sc->variants = keep;
    sc->n_variants = keepn;
    return rc;
}

static int fig7(ctx *c, tlbf_bench *b, tlbf_scenario *sc)
{
    const int runs = b->mode == TLBF_BENCH_TIMING ? 5 : 1;
    json_t *arr = json_array();
    json_object_set_new(b->root, "fig7", arr);
    printf("\nFig. 7 closed loop (%s, %g s simulated, accuracy %g, control at every dynamics "
           "evaluation,\n"
           "median of %d runs per variant; instructions per simulated second: marginal, model "
           "set-up excluded)\n",
           sc->source, sc->duration, sc->integrator.accuracy, runs);
    printf("  %-12s %8s %8s %8s %8s %9s %9s %10s %14s %10s %10s\n", "variant", "steps", "evals",
           "wall s", "cpu s", "RTF wall", "RTF cpu", "cf err", "ins/sim s", "x realizeA",
           "ins x rA");
    int met = 1;
    for (int v = 0; v < sc->n_variants; ++v) {
        tlbf_bench_series ser;
        tlbf_scenario_result res;
        if (tlbf_bench_series_init(&ser, runs, &c->err)) return -1;
        int rc = run_variant(sc, v, runs, b, &ser, &res, &c->err);
        if (rc) {
            tlbf_bench_series_free(&ser);
            tlbf_scenario_result_free(&res);
            return -1;
        }
        const tlbf_variant_result *vr = &res.v[0];
        char name[128], c1[32], c2[32];
        snprintf(name, sizeof name, "fig7/%s", vr->variant);
        tlbf_bench_figure f;
        tlbf_bench_figure_init(&f, name, "simulated second");
        tlbf_bench_series_summary(&ser, &f);
        f.peer = "realize_acceleration";
        rc = tlbf_bench_add(b, &f, &c->err);
        tlbf_bench_series_free(&ser);
        const double rtf = 1e6 / f.median_us;
        met &= rtf >= 20;
        printf("  %-12s %8ld %8ld %8.3f %8.3f %9.2f %9.2f %10.2e %14s %10.0f %10s\n", vr->variant,
               vr->steps, vr->evaluations, vr->wall_seconds, vr->cpu_seconds, rtf,
               vr->cpu_real_time_factor, vr->max_closed_form_error,
               tlbf_bench_fmt_count(c1, ins(b, &f)), f.time_ratio,
               tlbf_bench_fmt_count(c2, ins_ratio(b, &f)));
        json_t *o = json_object();
        json_object_set_new(o, "variant", json_string(vr->variant));
        json_object_set_new(o, "steps", json_integer(vr->steps));
        json_object_set_new(o, "evaluations", json_integer(vr->evaluations));
        json_object_set_new(o, "real_time_factor", json_real(rtf));
        json_object_set_new(o, "cpu_real_time_factor", json_real(vr->cpu_real_time_factor));
        json_object_set_new(o, "max_closed_form_error", json_real(vr->max_closed_form_error));
        json_array_append_new(arr, o);
        tlbf_scenario_result_free(&res);
        if (rc) return -1;
    }
    printf("  aim: at least 20x faster than real time (wall clock, every variant): %s\n",
           met ? "met" : "NOT met");
    return 0;
}

/* the same run at lower integrator accuracy: cost against the closed-form error */
static int accuracy_sweep(tlbf_scenario *sc, tlbf_error *err)
{
    printf("\nThe same run at other integrator accuracies (closed-form error vs speed)\n");
    printf("  %-9s %-12s %8s %8s %9s %9s %10s\n", "accuracy", "variant", "steps", "evals",
           "RTF wall", "RTF cpu", "cf err");
    const double accs[] = {1e-9, 1e-8, 1e-7, 1e-6};
    tlbf_scenario_options so = {NULL, 1, 0};
    for (int a = 0; a < (int)(sizeof accs / sizeof accs[0]); ++a) {
        tlbf_scenario_result ra;
        double keep = sc->integrator.accuracy, keepc = sc->integrator.constraint_tolerance;
        sc->integrator.accuracy = accs[a];
        sc->integrator.constraint_tolerance = 0;
        int rc = tlbf_scenario_run(sc, &so, &ra, err);
        sc->integrator.accuracy = keep;
        sc->integrator.constraint_tolerance = keepc;
        if (rc) return -1;
        for (int v = 0; v < ra.n_variants; ++v)
            printf("  %-9.0e %-12s %8ld %8ld %9.2f %9.2f %10.2e\n", accs[a], ra.v[v].variant,
                   ra.v[v].steps, ra.v[v].evaluations, ra.v[v].real_time_factor,
                   ra.v[v].cpu_real_time_factor, ra.v[v].max_closed_form_error);
        tlbf_scenario_result_free(&ra);
    }
    return 0;
}

static int parse(int argc, char **argv, options *o)
{
    o->model = TLBF_SOURCE_DIR "/models/shoulder_desapio13.json";
    o->scen = TLBF_SOURCE_DIR "/models/scenarios/fig7.json";
    o->out = ".";
    o->json = NULL;
    o->iters = 1000;
    o->reps = 11;
    o->quick = o->callgrind = 0;
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--model") && i + 1 < argc)
            o->model = argv[++i];
        else if (!strcmp(argv[i], "--scenario") && i + 1 < argc)
            o->scen = argv[++i];
        else if (!strcmp(argv[i], "--json") && i + 1 < argc)
            o->json = argv[++i];
        else if (!strcmp(argv[i], "--out") && i + 1 < argc)
            o->out = argv[++i];
        else if (!strcmp(argv[i], "--iterations") && i + 1 < argc)
            o->iters = atol(argv[++i]);
        else if (!strcmp(argv[i], "--reps") && i + 1 < argc)
            o->reps = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--quick"))
            o->quick = 1;
        else if (!strcmp(argv[i], "--callgrind"))
            o->callgrind = 1;
        else {
            printf("usage: bench_control [--model FILE] [--scenario FILE] [--iterations N] [--reps "
                   "N]\n"
                   "                     [--out DIR] [--json FILE] [--quick] [--callgrind]\n");
            return strcmp(argv[i], "--help") ? 2 : 0;
        }
    }
    if (o->iters < 1 || o->reps < 1) {
        fprintf(stderr, "bench_control: error: --iterations and --reps must be >= 1\n");
        return 2;
    }
    return -1;
}

static void cleanup(ctx *c)
{
    tlbf_sb_state_free(c->sbs);
    free(c->qsb);
    free(c->usb);
    free(c->q);
    free(c->u);
    free(c->q2);
    tlbf_control_buffers_free(&c->buf);
    tlbf_control_free(c->ctl);
    tlbf_state_free(c->st);
    tlbf_system_free(c->sys);
    tlbf_model_desc_free(&c->d);
}

/* writes --json FILE, or DIR/bench_control.json */
static int write_record(tlbf_bench *b, const options *o, tlbf_error *err)
{
    return o->json ? tlbf_bench_write_file(b, o->json, err) : tlbf_bench_write(b, o->out, err);
}

int main(int argc, char **argv)
{
    options o;
    int prc = parse(argc, argv, &o);
    if (prc >= 0) return prc;
    openblas_set_num_threads(1); /* as the scenario driver does: 13 x 13 matrices */
    tlbf_bench b;
    static ctx c;
    if (tlbf_bench_open(&b, "bench_control", tlbf_bench_mode_select(o.callgrind, o.quick), &c.err))
        return die(&c.err);
    if (b.mode == TLBF_BENCH_CALLGRIND)
        o.reps = 1, o.iters = 200;
    else if (b.mode == TLBF_BENCH_QUICK)
        o.reps = 3, o.iters = 20;
    tlbf_bench_series ser[NQ];
    for (int w = 0; w < NQ; ++w)
        if (tlbf_bench_series_init(&ser[w], o.reps, &c.err)) return die(&c.err);
    if (setup(&c, o.model) || measure(&c, &b, o.reps, o.iters, ser) ||
        report_queries(&c, &b, ser, o.reps, o.iters, o.model))
        return die(&c.err);
    for (int w = 0; w < NQ; ++w)
        tlbf_bench_series_free(&ser[w]);
    json_t *par = tlbf_bench_parameters(&b);
    json_object_set_new(par, "model", json_string(o.model));
    json_object_set_new(par, "scenario", json_string(o.scen));
    json_object_set_new(par, "n", json_integer(c.n));
    json_object_set_new(par, "mc", json_integer(c.mc));
    json_object_set_new(par, "np", json_integer(c.np));
    json_object_set_new(par, "repetitions", json_integer(o.reps));
    json_object_set_new(par, "calls_per_repetition", json_integer(o.iters));

    tlbf_scenario sc;
    if (tlbf_scenario_read(o.scen, &sc, &c.err)) return die(&c.err);
    if (b.mode == TLBF_BENCH_QUICK) sc.duration = 0.05; /* exercises the loop, nothing more */
    json_object_set_new(par, "fig7_duration_s", json_real(sc.duration));
    if (fig7(&c, &b, &sc) || (b.mode == TLBF_BENCH_TIMING && accuracy_sweep(&sc, &c.err)))
        return die(&c.err);
    if (write_record(&b, &o, &c.err)) return die(&c.err);
    tlbf_scenario_free(&sc);
    tlbf_bench_close(&b);
    cleanup(&c);
    return 0;
}
