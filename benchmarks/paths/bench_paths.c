/* bench_paths.c - cost of one muscle path evaluation (length and moment
 * arms) with tlbf's two path engines, the analytic one (muscles/) and
 * Simbody's CablePath (the bridge), in one run (docs/benchmarks.md,
 * docs/paths.md "How the engines compare"):
 *   - every shoulder muscle through the muscle set (tlbf_muscle_paths with
 *     L: kinematics, engine, Jacobian mapping), one muscle per system so the
 *     figure is that muscle's alone, both engines;
 *   - the whole shoulder's L matrix (all muscles, all coordinates) at one
 *     pose, both engines;
 *   - MuJoCo's sphere and cylinder paths (benchmarks/paths/mujoco_rig.c):
 *     mj_tendon (length and ten_J from MuJoCo's kinematics) against each
 *     engine solving the same ground points and surface poses plus the
 *     moment arms about the hinges (built with MuJoCo only).
 * Prints a table with the ratios analytic / CablePath and analytic / MuJoCo;
 * writes OUT/bench_paths.json.
 *
 *   bench_paths [--model FILE] [--variant V] [--out DIR] [--batches N]
 *               [--calls N] [--parts shoulder,mujoco] [--quick] [--callgrind]
 *
 * Timing: N batches (default 11) per figure group, the figures of a group in
 * rotating order inside each batch; each region is `calls` (200) evaluations over
 * a fixed cycle of poses (CablePath regions a tenth of them, at least 2).
 * Callgrind mode: one batch, each region dumped under its figure's name. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_bench.h"
#include "tlbf_dynamics.h"
#include "tlbf_model.h"
#include "tlbf_muscle.h"
#include "tlbf_simbody.h"
#ifdef TLBF_HAVE_MUJOCO
#include "mujoco_rig.h"
#endif

#include <cblas.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define N_POSES 16
#define MAX_FIGURES 160

typedef struct options {
    const char *model, *variant, *out;
    int model_given, batches, calls, quick, callgrind;
    int shoulder, mujoco; /* the parts to run (--parts) */
} options;

#define HOLZBAUR_MODEL TLBF_SOURCE_DIR "/../shared/data/holzbaur2005_upper_limb/upper_limb.osim"

static int fail(const tlbf_error *err)
{
    fprintf(stderr, "bench_paths: error: %s\n", err->message);
    return 1;
}

/* One measured operation: evaluation number k (poses cycle with k). */
typedef int (*op_fn)(void *ctx, int k, tlbf_error *err);

typedef struct figure_def {
    char name[96];
    const char *per;
    op_fn fn;
    void *ctx;
    int calls; /* per region */
    tlbf_bench_series series;
} figure_def;

typedef struct bench_run {
    tlbf_bench b;
    options o;
    figure_def fig[MAX_FIGURES];
    int n_fig;
} bench_run;

static figure_def *add_figure(bench_run *r, const char *name, const char *per, op_fn fn, void *ctx,
                              int slow, tlbf_error *err)
{
    if (r->n_fig == MAX_FIGURES) {
        tlbf_error_set(err, TLBF_EINVAL, "more than %d figures", MAX_FIGURES);
        return NULL;
    }
    figure_def *f = &r->fig[r->n_fig];
    snprintf(f->name, sizeof f->name, "%s", name);
    f->per = per;
    f->fn = fn;
    f->ctx = ctx;
    f->calls = slow ? (r->o.calls / 10 > 2 ? r->o.calls / 10 : 2) : r->o.calls;
    if (tlbf_bench_series_init(&f->series, r->o.batches, err)) return NULL;
    ++r->n_fig;
    return f;
}

/* Figures first..last-1 as one group: a warm-up call each, then the batches,
 * rotating the order so load drifts hit all alike. */
static int measure_group(bench_run *r, int first, int last, tlbf_error *err)
{
    const int n = last - first;
    for (int i = first; i < last; ++i) /* the last pose: no region starts where it ended */
        if (r->fig[i].fn(r->fig[i].ctx, N_POSES - 1, err)) return -1;
    for (int bt = 0; bt < r->o.batches; ++bt)
        for (int j = 0; j < n; ++j) {
            figure_def *f = &r->fig[first + (j + bt) % n];
            int rc = 0;
            tlbf_bench_mark m = tlbf_bench_start(&r->b);
            for (int k = 0; k < f->calls && !rc; ++k)
                rc = f->fn(f->ctx, k, err);
            tlbf_bench_sample x = tlbf_bench_stop(&r->b, &m);
            if (rc) return rc;
            tlbf_bench_series_push(&f->series, &x, f->calls);
            if (r->b.mode == TLBF_BENCH_CALLGRIND)
                tlbf_bench_series_callgrind(&f->series, tlbf_bench_dump(&r->b, f->name), f->calls);
        }
    return 0;
}

/* ------------------------------------------------------ shoulder muscles */

/* The shoulder-spanning muscles of Holzbaur et al. (2005) the issue names;
 * a model that has none of them (the shipped shoulder, whose muscles are
 * all shoulder muscles) is measured whole. */
static const char *const shoulder_muscles[] = {
    "DELT1", "DELT2", "DELT3", "SUPSP", "INFSP", "SUBSC", "TMIN",    "TMAJ",     "PECM1",
    "PECM2", "PECM3", "LAT1",  "LAT2",  "LAT3",  "CORB",  "BIClong", "BICshort", "TRIlong"};
#define N_SHOULDER_NAMES ((int)(sizeof shoulder_muscles / sizeof shoulder_muscles[0]))

typedef struct muscle_ctx {
    tlbf_system *sys;
    tlbf_state *st;
    tlbf_muscle_set *set;
    int n, r;
    double *q;      /* N_POSES x n assembled configurations */
    double *length; /* r */
    double *L;      /* r x n */
} muscle_ctx;

/* length + L at pose k % N_POSES (set_q invalidates every cached stage) */
static int op_muscle_paths(void *vctx, int k, tlbf_error *err)
{
    muscle_ctx *c = vctx;
    if (tlbf_state_set_q(c->sys, c->st, c->q + (size_t)(k % N_POSES) * c->n, err)) return -1;
    return tlbf_muscle_paths(c->set, c->st, c->length, c->L, NULL, err);
}

/* The same with paths the engine refuses (their rows NaN): the whole
 * model's L as a caller gets it. */
static int op_all_paths(void *vctx, int k, tlbf_error *err)
{
    int rc = op_muscle_paths(vctx, k, err);
    return rc == TLBF_ENUMERIC ? 0 : rc;
}

/* N_POSES configurations: each independent coordinate at a fixed fraction
 * of its range (a fixed function of the pose and coordinate index, so every
 * run evaluates the same poses), dependents assembled. */
static int make_poses(muscle_ctx *c, tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(c->sys);
    double *q = c->q;
    for (int p = 0; p < N_POSES; ++p) {
        for (int i = 0; i < c->n; ++i) {
            const tlbf_coordinate_desc *cd = &d->coords[tlbf_system_coordinate_desc(c->sys, i)];
            const double lo = cd->range[0], hi = cd->range[1];
            const double f = 0.5 + 0.4 * sin(1.7 * p + 0.9 * i);
            q[i] = hi > lo ? lo + f * (hi - lo) : cd->default_value;
        }
        if (tlbf_state_set_q(c->sys, c->st, q, err) || tlbf_state_assemble(c->sys, c->st, err))
            return -1;
        tlbf_state_get_q(c->sys, c->st, q);
        q += c->n;
    }
    return 0;
}

static int muscle_ctx_open(muscle_ctx *c, const tlbf_model_desc *d, tlbf_path_engine engine,
                           tlbf_error *err)
{
    memset(c, 0, sizeof *c);
    if (tlbf_system_build(d, &c->sys, err) || tlbf_state_create(c->sys, &c->st, err) ||
        tlbf_muscle_set_create(c->sys, engine, &c->set, err))
        return -1;
    c->n = tlbf_system_n(c->sys);
    c->r = tlbf_muscle_set_count(c->set);
    c->q = malloc(sizeof(double) * N_POSES * (size_t)c->n);
    c->length = malloc(sizeof(double) * (size_t)c->r);
    c->L = malloc(sizeof(double) * (size_t)c->r * (size_t)c->n);
    if (!c->q || !c->length || !c->L) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    return make_poses(c, err);
}

static void muscle_ctx_close(muscle_ctx *c)
{
    tlbf_muscle_set_free(c->set);
    tlbf_state_free(c->st);
    tlbf_system_free(c->sys);
    free(c->q);
    free(c->length);
    free(c->L);
    memset(c, 0, sizeof *c);
}

typedef struct shoulder {
    tlbf_model_desc d;
    int n_sel, sel[64]; /* muscles selected, description indices */
    int measured[64];   /* 1: both engines solve it at every pose */
    char why[64][1100]; /* else the first engine's error */
    int n_measured;
    muscle_ctx whole[3]; /* the measured muscles together: analytic, simbody, and analytic
                            on Simbody's frame Jacobians (the muscle set's other route) */
    muscle_ctx all;      /* every muscle of the model, analytic, unsolved paths included */
    int all_unsolved;    /* muscle-poses of `all` the engine refuses, of N_POSES r */
    int all_index[64];
    muscle_ctx *one;     /* 2 per selected muscle: analytic, simbody */
} shoulder;

static int shoulder_select(shoulder *s)
{
    s->n_sel = 0;
    for (int k = 0; k < N_SHOULDER_NAMES && s->n_sel < 64; ++k) {
        int i = tlbf_model_find_muscle(&s->d, shoulder_muscles[k]);
        if (i >= 0) s->sel[s->n_sel++] = i;
    }
    if (s->n_sel == 0)
        for (int i = 0; i < s->d.n_muscles && s->n_sel < 64; ++i)
            s->sel[s->n_sel++] = i;
    return s->n_sel;
}

/* The model with only the given muscles (the system keeps its own copy). */
static int muscles_ctx(shoulder *s, const int *idx, int n, tlbf_path_engine e, muscle_ctx *c,
                       tlbf_error *err)
{
    tlbf_muscle_desc *m = malloc(sizeof *m * (size_t)n);
    if (!m) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    for (int k = 0; k < n; ++k)
        m[k] = s->d.muscles[idx[k]]; /* shallow: only read while building */
    tlbf_model_desc view = s->d;
    view.n_muscles = n;
    view.muscles = m;
    int rc = muscle_ctx_open(c, &view, e, err);
    free(m);
    return rc;
}

/* Every pose once: a path an engine cannot solve (a surface it does not
 * wrap yet, no convergence) leaves the muscle out, with the reason. */
static int probe(muscle_ctx *c, tlbf_error *err)
{
    for (int p = 0; p < N_POSES; ++p)
        if (op_muscle_paths(c, p, err)) return -1;
    return 0;
}

static int shoulder_read(bench_run *r, shoulder *s, tlbf_error *err)
{
    tlbf_notes notes = {0};
    int rc = tlbf_model_read(r->o.model, r->o.variant, NULL, &s->d, &notes, err);
    if (!rc && s->d.n_muscles == 0 && !r->o.model_given) {
        /* a shipped model without muscles yet: Holzbaur's own */
        tlbf_model_desc_free(&s->d);
        r->o.model = HOLZBAUR_MODEL;
        r->o.variant = NULL;
        rc = tlbf_model_read(r->o.model, NULL, NULL, &s->d, &notes, err);
    }
    tlbf_notes_free(&notes);
    if (rc) return rc;
    if (s->d.n_muscles == 0)
        return tlbf_error_set(err, TLBF_EINVAL, "%s: the model has no muscles", r->o.model);
    return 0;
}

static int shoulder_open(bench_run *r, shoulder *s, tlbf_error *err)
{
    memset(s, 0, sizeof *s);
    if (shoulder_read(r, s, err)) return -1;
    shoulder_select(s);
    s->one = calloc((size_t)(2 * s->n_sel), sizeof *s->one);
    if (!s->one) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    int idx[64];
    for (int k = 0; k < s->n_sel; ++k) {
        tlbf_error why = {0};
        int rc = 0;
        for (int e = 0; e < 2 && !rc; ++e) {
            if (muscles_ctx(s, &s->sel[k], 1, e ? TLBF_PATHS_SIMBODY : TLBF_PATHS_ANALYTIC,
                            &s->one[2 * k + e], err))
                return -1;
            rc = probe(&s->one[2 * k + e], &why);
            if (rc)
                snprintf(s->why[k], sizeof s->why[k], "%s engine: %s", e ? "simbody" : "analytic",
                         why.message);
        }
        s->measured[k] = !rc;
        if (rc) /* not measured: free its systems now */
            muscle_ctx_close(&s->one[2 * k]), muscle_ctx_close(&s->one[2 * k + 1]);
        if (!rc) idx[s->n_measured++] = s->sel[k];
    }
    if (s->n_measured == 0)
        return tlbf_error_set(err, TLBF_EINVAL, "%s: no muscle both engines solve", r->o.model);
    int *every = s->all_index, n_all = s->d.n_muscles < 64 ? s->d.n_muscles : 64;
    for (int i = 0; i < n_all; ++i)
        every[i] = i;
    for (int e = 0; e < 2; ++e)
        if (muscles_ctx(s, idx, s->n_measured, e ? TLBF_PATHS_SIMBODY : TLBF_PATHS_ANALYTIC,
                        &s->whole[e], err))
            return -1;
    if (muscles_ctx(s, idx, s->n_measured, TLBF_PATHS_ANALYTIC, &s->whole[2], err) ||
        muscles_ctx(s, every, n_all, TLBF_PATHS_ANALYTIC, &s->all, err))
        return -1;
    for (int p = 0; p < N_POSES; ++p) {
        tlbf_error why;
        if (op_muscle_paths(&s->all, p, &why) == TLBF_ENUMERIC)
            for (int i = 0; i < s->all.r; ++i)
                s->all_unsolved += !tlbf_muscle_path_solved(s->all.set, i);
    }
    return tlbf_muscle_set_use_kinematics(s->whole[2].set, TLBF_MUSCLE_KINEMATICS_SIMBODY, err);
}

static void shoulder_close(shoulder *s)
{
    for (int e = 0; e < 3; ++e)
        muscle_ctx_close(&s->whole[e]);
    muscle_ctx_close(&s->all);
    for (int k = 0; s->one && k < 2 * s->n_sel; ++k)
        muscle_ctx_close(&s->one[k]);
    free(s->one);
    tlbf_model_desc_free(&s->d);
}

/* per muscle: simbody then analytic (the analytic figure's peer) */
static int shoulder_figures(bench_run *r, shoulder *s, tlbf_error *err)
{
    char name[96];
    int first = r->n_fig;
    for (int k = 0; k < s->n_sel; ++k) {
        const char *mn = s->d.muscles[s->sel[k]].name;
        if (!s->measured[k]) continue;
        snprintf(name, sizeof name, "shoulder/%s/simbody", mn);
        if (!add_figure(r, name, "path evaluation", op_muscle_paths, &s->one[2 * k + 1], 1, err))
            return -1;
        snprintf(name, sizeof name, "shoulder/%s/analytic", mn);
        if (!add_figure(r, name, "path evaluation", op_muscle_paths, &s->one[2 * k], 0, err))
            return -1;
    }
    if (measure_group(r, first, r->n_fig, err)) return -1;
    first = r->n_fig;
    if (!add_figure(r, "shoulder/L/simbody", "L matrix", op_muscle_paths, &s->whole[1], 1, err) ||
        !add_figure(r, "shoulder/L/analytic", "L matrix", op_muscle_paths, &s->whole[0], 0, err) ||
        !add_figure(r, "shoulder/L/analytic_simbody_kinematics", "L matrix", op_muscle_paths,
                    &s->whole[2], 0, err) ||
        !add_figure(r, "shoulder/L_all_muscles/analytic_alone", "L matrix", op_all_paths, &s->all,
                    0, err))
        return -1;
    return measure_group(r, first, r->n_fig, err);
}

/* ------------------------------------------------------ MuJoCo's paths */

#ifdef TLBF_HAVE_MUJOCO
typedef struct mj_ctx {
    tlbf_mjrig rig;
    mjData *own;           /* the rig's own data (rig.d points at a pose's while measuring) */
    mjData *pose[N_POSES]; /* MuJoCo's kinematics (and tendon) at each pose */
    tlbf_sb_paths *cable;
    double point_force[3 * TLBF_MJRIG_MAX_POINTS], wrap_force[6], arm[TLBF_MJRIG_MAX_JOINTS];
    int contact[1];
    int n_wrapped; /* poses whose path wraps */
    tlbf_path_solution sol;
} mj_ctx;

static int op_mujoco(void *vctx, int k, tlbf_error *err)
{
    (void)err;
    mj_ctx *c = vctx;
    c->rig.d = c->pose[k % N_POSES];
    tlbf_mjrig_tendon(&c->rig);
    return 0;
}

/* an engine on MuJoCo's ground points and surface pose, plus the moment
 * arms about the hinges: what mj_tendon computes */
static int op_engine(mj_ctx *c, int k, int cable, tlbf_error *err)
{
    tlbf_mjrig *r = &c->rig;
    r->d = c->pose[k % N_POSES];
    tlbf_mjrig_fill_input(r);
    const tlbf_wrap_surface *surf = r->n_wraps ? &r->surface : NULL;
    int rc = cable ? tlbf_sb_paths_solve(c->cable, 0, &r->in, &c->sol, err)
                   : tlbf_wrap_path_solve(surf, &r->layout, &r->in, &c->sol, err);
    if (!rc) tlbf_mjrig_moment_arms(r, &c->sol, c->arm);
    return rc;
}
static int op_analytic(void *c, int k, tlbf_error *err)
{
    return op_engine(c, k, 0, err);
}
static int op_cable(void *c, int k, tlbf_error *err)
{
    return op_engine(c, k, 1, err);
}

/* N_POSES poses spread over the case's range (a fixed sequence) where
 * OpenSim's semantics claim MuJoCo's geometry and both engines solve the
 * path: all three figures evaluate the same paths. */
static int mj_open(mj_ctx *c, tlbf_mjrig_case which, const char *dir, tlbf_error *err)
{
    memset(c, 0, sizeof *c);
    if (tlbf_mjrig_open(&c->rig, which, dir, err)) return -1;
    c->own = c->rig.d;
    c->sol.point_force = c->point_force;
    c->sol.wrap_force = c->wrap_force;
    c->sol.wrap_contact = c->contact;
    const tlbf_wrap_surface *surf = c->rig.n_wraps ? &c->rig.surface : NULL;
    if (tlbf_sb_paths_create(c->rig.n_wraps, surf, 1, &c->rig.layout, &c->cable, err)) return -1;
    int p = 0;
    for (int cand = 0; cand < 100 * N_POSES && p < N_POSES; ++cand) {
        double q[TLBF_MJRIG_MAX_JOINTS];
        for (int j = 0; j < c->rig.n_joints; ++j)
            q[j] = c->rig.q_lo[j] +
                (c->rig.q_hi[j] - c->rig.q_lo[j]) * (0.5 + 0.45 * sin(2.3 * cand + 1.1 * j));
        if (!c->pose[p] && !(c->pose[p] = mj_makeData(c->rig.m)))
            return tlbf_error_set(err, TLBF_ENOMEM, "%s: mj_makeData", c->rig.name);
        c->rig.d = c->pose[p];
        tlbf_mjrig_set_q(&c->rig, q);
        tlbf_error skip = {0};
        if (tlbf_mjrig_mujoco_on_quadrant(&c->rig, 0) && !op_engine(c, p, 0, &skip) &&
            !op_engine(c, p, 1, &skip)) {
            c->n_wrapped += c->contact[0];
            ++p;
        }
    }
    c->rig.d = c->own;
    if (p < N_POSES)
        return tlbf_error_set(err, TLBF_ENUMERIC, "%s: fewer than %d poses both engines solve",
                              c->rig.name, N_POSES);
    return 0;
}

static void mj_close(mj_ctx *c)
{
    for (int p = 0; p < N_POSES; ++p)
        if (c->pose[p]) mj_deleteData(c->pose[p]);
    if (c->cable) tlbf_sb_paths_free(c->cable);
    c->rig.d = c->own;
    tlbf_mjrig_close(&c->rig);
}

/* per case: mujoco (the peer), cablepath, analytic */
static int mujoco_figures(bench_run *r, mj_ctx *cases, tlbf_error *err)
{
    char dir[1100], name[96];
    snprintf(dir, sizeof dir, "%s/mjcf", r->o.out);
    if (tlbf_bench_make_dirs(dir, err)) return -1;
    const int first = r->n_fig;
    json_t *wrapped = json_object(); /* of the N_POSES poses, per case */
    json_object_set_new(tlbf_bench_parameters(&r->b), "mujoco_poses_wrapped", wrapped);
    for (int c = 0; c < TLBF_MJRIG_N_CASES; ++c) {
        if (mj_open(&cases[c], c, dir, err)) return -1;
        const char *cn = cases[c].rig.name;
        json_object_set_new(wrapped, cn, json_integer(cases[c].n_wrapped));
        snprintf(name, sizeof name, "mujoco/%s/mujoco", cn);
        if (!add_figure(r, name, "path evaluation", op_mujoco, &cases[c], 0, err)) return -1;
        snprintf(name, sizeof name, "mujoco/%s/cablepath", cn);
        if (!add_figure(r, name, "path evaluation", op_cable, &cases[c], 1, err)) return -1;
        snprintf(name, sizeof name, "mujoco/%s/analytic", cn);
        if (!add_figure(r, name, "path evaluation", op_analytic, &cases[c], 0, err)) return -1;
    }
    return measure_group(r, first, r->n_fig, err);
}
#endif

/* ------------------------------------------------------------ report */

/* Adds every figure (peers first: the analytic figure's peer is the one
 * before it in its triple or pair) and prints the table. */
static int report(bench_run *r, tlbf_error *err)
{
    const int cg = r->b.mode == TLBF_BENCH_CALLGRIND;
    printf("%-34s %10s %12s %9s %9s\n", "figure", "median us", "instructions", "t ratio",
           "ins ratio");
    for (int i = 0; i < r->n_fig; ++i) {
        figure_def *f = &r->fig[i];
        tlbf_bench_figure x;
        tlbf_bench_figure_init(&x, f->name, f->per);
        tlbf_bench_series_summary(&f->series, &x);
        const size_t len = strlen(f->name);
        const int analytic = len > 9 && !strcmp(f->name + len - 9, "/analytic");
        const int mujoco_case = !strncmp(f->name, "mujoco/", 7);
        /* analytic vs its CablePath twin (the figure before it) */
        if (analytic) x.peer = r->fig[i - 1].name;
        /* the same muscle set on Simbody's frame Jacobians: the tree route is its peer */
        const int kin = len > 19 && !strcmp(f->name + len - 19, "_simbody_kinematics");
        if (kin) x.peer = r->fig[i - 1].name;
        if (tlbf_bench_add(&r->b, &x, err)) return -1;
        if (analytic && mujoco_case &&
            tlbf_bench_add_ratio(&r->b, f->name, r->fig[i - 2].name, err))
            return -1;
        char c1[32], c2[32], c3[32];
        printf("%-34s %10.3f %12s %9s %9s\n", f->name, x.median_us,
               tlbf_bench_fmt_count(c1, cg ? x.callgrind_instructions : x.perf_instructions),
               tlbf_bench_fmt_ratio(c2, x.time_ratio),
               tlbf_bench_fmt_ratio(c3, cg ? x.callgrind_ratio : x.perf_ratio));
        if (analytic) { /* the speed-up, easier to read than a small ratio */
            const double ins = 1 / (cg ? x.callgrind_ratio : x.perf_ratio);
            printf("%-34s %10s %12s %8.1fx %8s\n", "  CablePath / analytic", "", "",
                   1 / x.time_ratio, isfinite(ins) ? tlbf_bench_fmt_ratio(c3, ins) : "n/a");
        }
        if (analytic && mujoco_case) {
            tlbf_bench_figure m;
            tlbf_bench_find(&r->b, r->fig[i - 2].name, &m);
            printf("%-34s %10s %12s %9.3f %9s\n", "  analytic / mujoco", "", "",
                   x.median_us / m.median_us,
                   tlbf_bench_fmt_ratio(c3,
                                        cg ? x.callgrind_instructions / m.callgrind_instructions
                                           : x.perf_instructions / m.perf_instructions));
        }
    }
    return 0;
}

static int parse(int argc, char **argv, options *o)
{
    o->model = TLBF_SOURCE_DIR "/models/shoulder_desapio13.json";
    o->variant = NULL;
    o->out = ".";
    o->batches = 11;
    o->calls = 200;
    o->quick = o->callgrind = o->model_given = 0;
    o->shoulder = o->mujoco = 1;
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--model") && i + 1 < argc)
            o->model = argv[++i], o->model_given = 1;
        else if (!strcmp(argv[i], "--variant") && i + 1 < argc)
            o->variant = argv[++i];
        else if (!strcmp(argv[i], "--out") && i + 1 < argc)
            o->out = argv[++i];
        else if (!strcmp(argv[i], "--batches") && i + 1 < argc)
            o->batches = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--calls") && i + 1 < argc)
            o->calls = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--parts") && i + 1 < argc) {
            const char *p = argv[++i];
            o->shoulder = strstr(p, "shoulder") != NULL;
            o->mujoco = strstr(p, "mujoco") != NULL;
        } else if (!strcmp(argv[i], "--quick"))
            o->quick = 1;
        else if (!strcmp(argv[i], "--callgrind"))
            o->callgrind = 1;
        else {
            int help = !strcmp(argv[i], "--help");
            fprintf(help ? stdout : stderr,
                    "usage: bench_paths [--model FILE] [--variant V] [--out DIR] [--batches N] "
                    "[--calls N] [--parts shoulder,mujoco] [--quick] [--callgrind]\n");
            return help ? 0 : 2;
        }
    }
    if (!o->shoulder && !o->mujoco) {
        fprintf(stderr, "bench_paths: error: --parts takes shoulder, mujoco or both\n");
        return 2;
    }
    if (o->batches < 1 || o->calls < 1) {
        fprintf(stderr, "bench_paths: error: --batches and --calls must be >= 1\n");
        return 2;
    }
    return -1;
}

int main(int argc, char **argv)
{
    bench_run *r = calloc(1, sizeof *r);
    if (!r) return 1;
    int prc = parse(argc, argv, &r->o);
    if (prc >= 0) return free(r), prc;
    openblas_set_num_threads(1); /* spinning workers would make callgrind's counts vary */
    tlbf_error err = {0};
    if (tlbf_bench_open(&r->b, "bench_paths", tlbf_bench_mode_select(r->o.callgrind, r->o.quick),
                        &err))
        return fail(&err);
    if (r->b.mode == TLBF_BENCH_CALLGRIND)
        r->o.batches = 1;
    else if (r->b.mode == TLBF_BENCH_QUICK)
        r->o.batches = 2, r->o.calls = 4;
    static shoulder s;
    int rc = r->o.shoulder && (shoulder_open(r, &s, &err) || shoulder_figures(r, &s, &err));
#ifdef TLBF_HAVE_MUJOCO
    static mj_ctx mj[TLBF_MJRIG_N_CASES];
    if (!rc && r->o.mujoco) rc = mujoco_figures(r, mj, &err);
#endif
    if (rc) return fail(&err);
    json_t *par = tlbf_bench_parameters(&r->b);
    json_object_set_new(par, "parts",
                        json_string(r->o.shoulder && r->o.mujoco ? "shoulder,mujoco"
                                        : r->o.shoulder          ? "shoulder"
                                                                 : "mujoco"));
    json_object_set_new(par, "model", json_string(r->o.model));
    json_object_set_new(par, "variant", r->o.variant ? json_string(r->o.variant) : json_null());
    json_object_set_new(par, "coordinates", json_integer(s.whole[0].n));
    json_object_set_new(par, "muscles_measured", json_integer(s.n_measured));
    json_t *left = json_array();
    for (int k = 0; k < s.n_sel; ++k)
        if (!s.measured[k]) {
            json_t *x = json_object();
            json_object_set_new(x, "muscle", json_string(s.d.muscles[s.sel[k]].name));
            json_object_set_new(x, "reason", json_string(s.why[k]));
            json_array_append_new(left, x);
        }
    json_object_set_new(par, "muscles_left_out", left);
    json_object_set_new(par, "all_muscles", json_integer(s.all.r));
    json_object_set_new(par, "all_muscles_unsolved_muscle_poses", json_integer(s.all_unsolved));
    json_object_set_new(par, "poses", json_integer(N_POSES));
    json_object_set_new(par, "batches", json_integer(r->o.batches));
    json_object_set_new(par, "calls_per_region", json_integer(r->o.calls));
#ifdef TLBF_HAVE_MUJOCO
    json_object_set_new(par, "mujoco", json_string(mj_versionString()));
#else
    json_object_set_new(par, "mujoco", json_null());
#endif
    printf("path evaluations (length + moment arms), %s: %d muscles measured (alone, and "
           "together for L), %d coordinates, %d batches\n",
           r->o.model, s.n_measured, s.whole[0].n, r->o.batches);
    for (int k = 0; k < s.n_sel; ++k)
        if (!s.measured[k]) printf("left out: %s: %s\n", s.d.muscles[s.sel[k]].name, s.why[k]);
    printf("shoulder/L_all_muscles: all %d muscles, analytic; %d of %d muscle-poses unsolved "
           "(NaN rows)\n",
           s.all.r, s.all_unsolved, s.all.r * N_POSES);
    printf("instructions per evaluation: perf %s; callgrind %s\n", r->b.perf_status,
           r->b.callgrind_status);
    if (report(r, &err) || tlbf_bench_write(&r->b, r->o.out, &err)) return fail(&err);
    printf("wrote %s/bench_paths.json\n", r->o.out);
    for (int i = 0; i < r->n_fig; ++i)
        tlbf_bench_series_free(&r->fig[i].series);
#ifdef TLBF_HAVE_MUJOCO
    for (int c = 0; c < TLBF_MJRIG_N_CASES; ++c)
        mj_close(&mj[c]);
#endif
    shoulder_close(&s);
    tlbf_bench_close(&r->b);
    free(r);
    return 0;
}
