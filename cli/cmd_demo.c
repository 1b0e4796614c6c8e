/* cmd_demo.c - `tlbf demo [--out DIR]`: the main job. Runs a list of steps
 * (the tlbf_demo_step table below; later issues append theirs): the shipped
 * models (every models/NAME.json, every variant) and the OpenSim reference models
 * (TLBF_REFERENCE_DATA, default <source>/../shared/data), each summarized and
 * self-checked. Writes <name>.info.json / <name>.check.json per model and
 * demo_summary.json into DIR. Exits 1 if any check fails. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <glob.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "check_report.h"
#include "demo_forward.h"
#include "demo_views.h"
#include "load_model.h"
#include "momentarm_sweep.h"
#include "so_compare.h"
#include "model_report.h"
#include "posture_run.h"
#include "tlbf_qpbench.h"
#include "tlbf_control.h"

/* Everything a step needs; steps add their entries to `summary` (an array)
 * and count failures / skips. */
typedef struct tlbf_demo_ctx {
    const char *out_dir;    /* NULL: write nothing */
    const char *source_dir; /* the source tree (models/) */
    const char *data_dir;   /* reference data folder */
    tlbf_check_options check;
    int failures, skipped, passed;
    int explicit_step; /* the step was asked for by --only: missing data fails it */
    json_t *summary;
} tlbf_demo_ctx;

typedef int (*tlbf_demo_fn)(tlbf_demo_ctx *ctx);

typedef struct tlbf_demo_step {
    const char *name;
    const char *title;
    tlbf_demo_fn run;
} tlbf_demo_step;

/* ------------------------------------------------------------- helpers */

static void write_json(const tlbf_demo_ctx *ctx, const char *stem, const char *kind, json_t *j)
{
    if (!ctx->out_dir) return;
    char path[4096];
    snprintf(path, sizeof path, "%s/%s.%s.json", ctx->out_dir, stem, kind);
    if (json_dump_file(j, path, JSON_INDENT(2) | JSON_REAL_PRECISION(10)))
        tlbf_cli_error("demo: cannot write %s", path);
}

static void file_stem(const char *path, const char *variant, char *out, size_t size)
{
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    const char *dot = strrchr(base, '.');
    size_t len = dot ? (size_t)(dot - base) : strlen(base);
    snprintf(out, size, "%.*s%s%s", (int)len, base, variant ? "." : "", variant ? variant : "");
}

enum { MODEL_PASS, MODEL_FAIL, MODEL_SKIP };

/* Summarize and self-check one model. `optional_dynamics` (the third-party
 * reference files): a model without any mass (total mass 0: a kinematic
 * OpenSim file such as Holzbaur's upper_limb.osim), or whose numbers the
 * validation rejects as non-physical, is reported as skipped with the reason
 * rather than failed; every other error is a failure. */
static int demo_model(tlbf_demo_ctx *ctx, const char *path, const char *variant,
                      int optional_dynamics)
{
    char stem[512];
    file_stem(path, variant, stem, sizeof stem);
    printf("\n== %s%s%s\n", path, variant ? "  variant " : "", variant ? variant : "");
    fflush(stdout);
    json_t *entry = json_object();
    json_object_set_new(entry, "file", json_string(path));
    if (variant) json_object_set_new(entry, "variant", json_string(variant));
    tlbf_model_desc d;
    tlbf_error rerr = {0};
    int lrc = tlbf_cli_read_model(path, variant, 0, 0, &d, &rerr);
    if (lrc) {
        /* a third-party reference file whose numbers validation rejects (MoBL's
         * non-physical inertias, docs/opensim-import.md) is not a tlbf
         * failure: say so and skip it; anything else fails the demo */
        int skip = optional_dynamics && lrc == TLBF_ENUMERIC;
        if (skip)
            printf("  SKIPPED: the file's data is rejected by validation: %s\n", rerr.message);
        else
            tlbf_cli_report(&rerr);
        json_object_set_new(entry, "status", json_string(skip ? "skipped" : "failed"));
        json_object_set_new(entry, "reason", json_string(rerr.message));
        json_array_append_new(ctx->summary, entry);
        if (skip)
            ++ctx->skipped;
        else
            ++ctx->failures;
        return skip ? MODEL_SKIP : MODEL_FAIL;
    }
    tlbf_system *sys = NULL;
    tlbf_error err = {0};
    int rc = tlbf_cli_build_system(&d, 0, &sys, &err);
    tlbf_cli_info_text(stdout, &d, variant, sys, rc ? err.message : NULL, 1);
    json_t *info = tlbf_cli_info_json(&d, variant, sys, rc ? err.message : NULL);
    write_json(ctx, stem, "info", info);
    json_object_set(entry, "dof", json_object_get(info, "dof"));
    json_object_set(entry, "n", json_object_get(info, "n"));
    json_object_set(entry, "constraints", json_object_get(info, "constraints"));
    json_object_set(entry, "muscles", json_object_get(info, "muscles"));
    json_decref(info);
    int status;
    if (rc) {
        double total = 0;
        for (int b = 1; b < d.n_bodies; ++b)
            total += d.bodies[b].mass;
        int skip = optional_dynamics && !(total > 1e-12);
        if (skip)
            printf("  dynamics self-check skipped: the file has no mass properties at all "
                   "(a kinematic model)\n");
        else
            tlbf_cli_report(&err);
        json_object_set_new(entry, "status", json_string(skip ? "skipped" : "failed"));
        json_object_set_new(entry, "reason", json_string(err.message));
        status = skip ? MODEL_SKIP : MODEL_FAIL;
    } else {
        tlbf_check_result r;
        rc = tlbf_check_run(sys, &ctx->check, &r, &err);
        if (rc && rc != TLBF_ETOLERANCE) {
            tlbf_error_prefix(&err, "%s: ", path);
            tlbf_cli_report(&err);
            json_object_set_new(entry, "status", json_string("failed"));
            json_object_set_new(entry, "reason", json_string(err.message));
            status = MODEL_FAIL;
        } else {
            tlbf_cli_check_text(stdout, &d, &ctx->check, &r);
            json_t *cj = tlbf_cli_check_json(&d, &ctx->check, &r);
            write_json(ctx, stem, "check", cj);
            json_object_set(entry, "check", cj);
            json_decref(cj);
            if (rc) tlbf_cli_report(&err);
            json_object_set_new(entry, "status", json_string(r.passed ? "passed" : "failed"));
            status = r.passed ? MODEL_PASS : MODEL_FAIL;
        }
    }
    json_array_append_new(ctx->summary, entry);
    if (status == MODEL_PASS)
        ++ctx->passed;
    else if (status == MODEL_FAIL)
        ++ctx->failures;
    else
        ++ctx->skipped;
    tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
    fflush(stdout);
    return status;
}

/* --------------------------------------------------------------- steps */

/* Every native model the project ships, every variant. */
static int step_shipped_models(tlbf_demo_ctx *ctx)
{
    char pattern[4096];
    snprintf(pattern, sizeof pattern, "%s/models/*.json", ctx->source_dir);
    glob_t g;
    memset(&g, 0, sizeof g);
    int grc = glob(pattern, 0, NULL, &g);
    if (grc == GLOB_NOMATCH || g.gl_pathc == 0) {
        printf("no shipped models found (%s)\n", pattern);
        globfree(&g);
        return 0;
    }
    for (size_t i = 0; i < g.gl_pathc; ++i) {
        const char *path = g.gl_pathv[i];
        char **names = NULL;
        int count = 0;
        tlbf_error err = {0};
        if (tlbf_model_json_variants(path, &names, &count, &err)) {
            tlbf_cli_report(&err);
            ++ctx->failures;
            continue;
        }
        if (count == 0) demo_model(ctx, path, NULL, 0);
        for (int k = 0; k < count; ++k) {
            demo_model(ctx, path, names[k], 0);
            free(names[k]);
        }
        free(names);
    }
    globfree(&g);
    return 0;
}

/* The OpenSim reference models, when the data folder is there. */
static int step_reference_models(tlbf_demo_ctx *ctx)
{
    static const char *files[] = {
        "arm26/arm26.osim",
        "mobl2016_ideal_muscles/mobl_2016_ideal_muscles.osim",
        "holzbaur2005_upper_limb/upper_limb.osim",
    };
    struct stat sb;
    if (stat(ctx->data_dir, &sb) != 0 || !S_ISDIR(sb.st_mode)) {
        json_t *e = json_object();
        json_object_set_new(e, "file", json_string(ctx->data_dir));
        json_object_set_new(e, "reason", json_string("reference data folder not found"));
        if (ctx->explicit_step) {
            /* asked for by name: not running it is a failure, not a skip */
            tlbf_cli_error("demo: step 'reference': the reference data folder %s was not found; "
                           "set TLBF_REFERENCE_DATA to the folder that holds arm26/arm26.osim",
                           ctx->data_dir);
            ++ctx->failures;
            json_object_set_new(e, "status", json_string("failed"));
        } else {
            printf("reference data folder %s not found: reference models SKIPPED "
                   "(set TLBF_REFERENCE_DATA)\n",
                   ctx->data_dir);
            ++ctx->skipped;
            json_object_set_new(e, "status", json_string("skipped"));
        }
        json_array_append_new(ctx->summary, e);
        return 0;
    }
    for (size_t i = 0; i < sizeof files / sizeof files[0]; ++i) {
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", ctx->data_dir, files[i]);
        if (stat(path, &sb) != 0) {
            if (ctx->explicit_step) {
                tlbf_cli_error("demo: step 'reference': %s was not found in the reference data "
                               "folder (TLBF_REFERENCE_DATA)",
                               path);
                ++ctx->failures;
            } else {
                printf("\n== %s: not found, SKIPPED\n", path);
                ++ctx->skipped;
            }
            continue;
        }
        demo_model(ctx, path, NULL, 1);
    }
    return 0;
}

/* A file a step needs is missing from this source tree (TLBF_SOURCE_DIR
 * pointing at a private tree): asked for with --only, the step fails; else it
 * is not run. Returns 1 when missing. */
static int step_file_missing(tlbf_demo_ctx *ctx, const char *step, const char *path)
{
    struct stat sb;
    if (stat(path, &sb) == 0) return 0;
    if (ctx->explicit_step) {
        tlbf_cli_error("demo: step '%s': %s was not found (TLBF_SOURCE_DIR points at a source "
                       "tree without it)",
                       step, path);
        ++ctx->failures;
    } else {
        printf("%s not in this source tree: step not run\n", path);
    }
    return 1;
}

/* A step's verdict: its summary entry's status, the count, the output flushed. */
static void step_verdict(tlbf_demo_ctx *ctx, json_t *e, int ok)
{
    json_object_set_new(e, "status", json_string(ok ? "passed" : "failed"));
    json_array_append_new(ctx->summary, e);
    if (ok)
        ++ctx->passed;
    else
        ++ctx->failures;
    fflush(stdout);
}

/* Read and run a shipped scenario for a step, its summary entry started in *e;
 * *read_ok says whether sc must be freed. A failure is reported and recorded. */
static int run_step_scenario(tlbf_demo_ctx *ctx, const char *step, const char *path,
                             const char *out, json_t **e, tlbf_scenario *sc,
                             tlbf_scenario_result *res, int *read_ok)
{
    *e = json_object();
    json_object_set_new(*e, "step", json_string(step));
    json_object_set_new(*e, "file", json_string(path));
    memset(res, 0, sizeof *res);
    tlbf_error err = {0};
    int rc = tlbf_scenario_read(path, sc, &err);
    *read_ok = !rc;
    if (!rc) {
        tlbf_scenario_options so = {ctx->out_dir ? out : NULL, 0, 0.0};
        rc = tlbf_scenario_run(sc, &so, res, &err);
    }
    if (rc) {
        tlbf_cli_report(&err);
        json_object_set_new(*e, "message", json_string(err.message));
    }
    return rc;
}

/* Fig. 7 of the chapter (docs/control.md): humeral pointing with kp = 100, kv = 20
 * on the constrained and simple shoulders; checks the closed-form response, the
 * passive-joint condition and the constraints, and writes the figure. */
static int step_fig7(tlbf_demo_ctx *ctx)
{
    char path[4096], out[4200];
    snprintf(path, sizeof path, "%s/models/scenarios/fig7.json", ctx->source_dir);
    if (step_file_missing(ctx, "fig7", path)) return 0;
    if (ctx->out_dir) snprintf(out, sizeof out, "%s/fig7", ctx->out_dir);
    json_t *e;
    tlbf_scenario sc;
    tlbf_scenario_result res;
    int read_ok;
    const int rc = run_step_scenario(ctx, "fig7", path, out, &e, &sc, &res, &read_ok);
    int ok = !rc;
    if (!rc) {
        printf("%-12s %11s %12s %11s %8s  (limits 1e-6 rad, rounding, 1e-9)\n", "variant",
               "cf error", "max|S_p tau|", "max|phi|", "RTF");
        json_t *vs = json_array();
        for (int i = 0; i < res.n_variants; ++i) {
            const tlbf_variant_result *r = &res.v[i];
            int vok = r->status == 0 && r->max_closed_form_error < 1e-6 &&
                r->max_passive_torque <= 1e-12 * (r->max_torque > 1 ? r->max_torque : 1) &&
                r->max_constraint_error < 1e-9;
            ok &= vok;
            printf("%-12s %11.3e %12.3e %11.3e %8.1f  %s\n", r->variant, r->max_closed_form_error,
                   r->max_passive_torque, r->max_constraint_error, r->real_time_factor,
                   vok ? "ok" : "FAILED");
            json_t *o = json_object();
            json_object_set_new(o, "variant", json_string(r->variant));
            json_object_set_new(o, "max_closed_form_error", json_real(r->max_closed_form_error));
            json_object_set_new(o, "max_passive_torque", json_real(r->max_passive_torque));
            json_object_set_new(o, "max_constraint_error", json_real(r->max_constraint_error));
            json_object_set_new(o, "real_time_factor", json_real(r->real_time_factor));
            json_array_append_new(vs, o);
        }
        json_object_set_new(e, "variants", vs);
        for (int i = 1; i < res.n_variants && res.max_dtau; ++i)
            for (int j = 0; j < res.n_compare; ++j)
                printf("tau %-13s max |%s| %8.4f  max |%s| %8.4f  max |difference| %8.4f N m\n",
                       sc.figure_torques[j], res.v[0].variant, res.max_tau[j], res.v[i].variant,
                       res.max_tau[i * res.n_compare + j], res.max_dtau[i * res.n_compare + j]);
        if (ctx->out_dir) printf("figure: %s/fig7.svg, %s/fig7.png\n", out, out);
    }
    step_verdict(ctx, e, ok);
    tlbf_scenario_result_free(&res);
    if (read_ok) tlbf_scenario_free(&sc);
    return 0;
}

/* The humeral pointing of Fig. 7 driven by the 20 shoulder muscles through
 * the activation QP of the law (45) (docs/control.md, "Muscle actuation"):
 * where the QP is feasible the task acceleration must equal f* (1e-8) and
 * the constraints hold (1e-9), activations in [0, 1]; when and by how much
 * the muscles fall short is printed. */
static int step_fig7_muscles(tlbf_demo_ctx *ctx)
{
    char path[4096], out[4200];
    snprintf(path, sizeof path, "%s/models/scenarios/fig7_muscles.json", ctx->source_dir);
    if (step_file_missing(ctx, "fig7_muscles", path)) return 0;
    if (ctx->out_dir) snprintf(out, sizeof out, "%s/fig7_muscles", ctx->out_dir);
    json_t *e;
    tlbf_scenario sc;
    tlbf_scenario_result res;
    int read_ok;
    const int rc = run_step_scenario(ctx, "fig7_muscles", path, out, &e, &sc, &res, &read_ok);
    int ok = !rc;
    for (int i = 0; !rc && i < res.n_variants; ++i) {
        const tlbf_variant_result *r = &res.v[i];
        int vok = r->status == 0 && r->max_task_accel_error_feasible < 1e-8 &&
            r->max_constraint_error_feasible < 1e-9 && r->min_activation >= 0 &&
            r->max_activation <= 1;
        ok &= vok;
        printf("%-12s task accel error %.3g (limit 1e-8), max|phi| %.3g (1e-9), activations "
               "[%.3g, %.3g]; muscles short of (45) at %ld of %ld QPs (by up to %.3g N m, "
               "t = %.3g..%.3g s; reserves up to %.3g N m); %ld evaluations without a muscle "
               "whose path did not solve  %s\n",
               r->variant, r->max_task_accel_error_feasible, r->max_constraint_error_feasible,
               r->min_activation, r->max_activation, r->qp_infeasible, r->qp_solves,
               r->max_infeasible_residual, r->first_infeasible_t, r->last_infeasible_t,
               r->max_reserve_force, r->path_unsolved, vok ? "ok" : "FAILED");
        json_t *o = json_object();
        json_object_set_new(o, "variant", json_string(r->variant));
        json_object_set_new(o, "max_task_accel_error", json_real(r->max_task_accel_error_feasible));
        json_object_set_new(o, "qp_infeasible", json_integer(r->qp_infeasible));
        json_object_set_new(o, "qp_solves", json_integer(r->qp_solves));
        json_object_set_new(e, r->variant, o);
    }
    if (!rc && ctx->out_dir)
        printf("figure: %s/fig7_muscles.svg, per variant %s/<variant>_activations.svg\n", out, out);
    step_verdict(ctx, e, ok);
    tlbf_scenario_result_free(&res);
    if (read_ok) tlbf_scenario_free(&sc);
    return 0;
}

/* The activation-QP comparison at the reference size (50 muscles,
 * 7 equalities): accuracy is the pass criterion, times are printed as
 * ratios measured in this run (speed is a benchmark, never a test). */
static int step_qp(tlbf_demo_ctx *ctx)
{
    static const int muscles[] = {50}, equalities[] = {7};
    char out[4200];
    tlbf_qp_bench_config c;
    tlbf_qp_bench_config_default(&c);
    c.muscles = muscles;
    c.n_muscles = 1;
    c.equalities = equalities;
    c.n_equalities = 1;
    c.instances = 100;
    c.ipopt_instances = 10;
    c.out_dir = NULL;
    c.write_plot = 0;
    if (ctx->out_dir) {
        snprintf(out, sizeof out, "%s/qp", ctx->out_dir);
        if (mkdir(out, 0777) != 0 && errno != EEXIST) {
            tlbf_cli_error("demo: cannot create %s", out);
            ++ctx->failures;
            return 0;
        }
        c.out_dir = out;
    }
    tlbf_qp_bench_row *rows = NULL;
    int nr = 0, ok = 1;
    tlbf_error err = {0};
    json_t *e = json_object();
    json_object_set_new(e, "step", json_string("qp"));
    if (tlbf_qp_bench_run(&c, &rows, &nr, &err)) {
        tlbf_cli_report(&err);
        json_object_set_new(e, "message", json_string(err.message));
        ok = 0;
    } else {
        printf("%-17s %9s %10s %11s %10s %10s\n", "solver (50 x 7)", "success", "worst gap",
               "median us", "time/ipopt", "time/ref");
        json_t *rs = json_array();
        for (int k = 0; k < nr; ++k) {
            const tlbf_qp_bench_row *r = &rows[k];
            printf("%-17s %4d/%-4d %10.1e %11.1f %10.4f %10.2f\n", r->label, r->n_success,
                   r->n_feasible, r->worst_gap, r->median_time_us, r->ratio_to_ipopt,
                   r->ratio_to_reference);
            /* the default solver and the reference must be exact (at least 99%) and
             * every solver must recognise the infeasible instances */
            if (r->solver == TLBF_QP_SPHERE || r->solver == TLBF_QP_ACTIVE_SET)
                ok &= r->success_rate >= 0.99;
            ok &= r->n_infeasible_ok == r->n_infeasible;
            json_t *o = json_object();
            json_object_set_new(o, "solver", json_string(r->label));
            json_object_set_new(o, "success_rate", json_real(r->success_rate));
            json_object_set_new(o, "median_time_us", json_real(r->median_time_us));
            json_object_set_new(o, "ratio_to_ipopt", json_real(r->ratio_to_ipopt));
            json_object_set_new(o, "ratio_to_reference", json_real(r->ratio_to_reference));
            json_array_append_new(rs, o);
        }
        json_object_set_new(e, "solvers", rs);
        if (ctx->out_dir)
            printf("tables: %s/qpbench.{csv,json,md}; all sizes: tlbf qpbench --out DIR\n", out);
    }
    free(rows);
    step_verdict(ctx, e, ok);
    return 0;
}

/* d q / d q_swept along the couplings, for every system coordinate: 1 on
 * the swept one, the chain rule through each coupling (dependents of
 * dependents included), 0 elsewhere. */
static void coupling_slopes(const tlbf_system *sys, tlbf_state *st, int swept, double *slope_sys,
                            double *q_desc, double *slope_desc)
{
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    tlbf_state_desc_q(sys, st, q_desc, NULL);
    for (int c = 0; c < d->n_coords; ++c)
        slope_desc[c] = c == tlbf_system_coordinate_desc(sys, swept) ? 1.0 : 0.0;
    for (int pass = 0; pass < d->n_couplings; ++pass)
        for (int c = 0; c < d->n_couplings; ++c) {
            const tlbf_coupling_desc *cp = &d->couplings[c];
            if (!cp->active) continue;
            double x[8] = {0}, s = 0;
            for (int k = 0; k < cp->n_independent && k < 8; ++k)
                x[k] = q_desc[cp->independent[k]];
            for (int k = 0; k < cp->n_independent && k < 8; ++k)
                if (slope_desc[cp->independent[k]] != 0.0)
                    s += tlbf_function_derivative(&cp->function, x, 1, &k) *
                        slope_desc[cp->independent[k]];
            slope_desc[cp->dependent] = s;
        }
    for (int j = 0; j < tlbf_system_n(sys); ++j)
        slope_sys[j] = slope_desc[tlbf_system_coordinate_desc(sys, j)];
}

/* Fig. 9's independent checks at every 10th sample of a run: the moment arm
 * of the sweep equals (1) the unconstrained path Jacobian combined with the
 * coupling slopes, -(dl/dq_swept + sum_j c_j dl/dq_j), and (2) the central
 * difference (h = 1e-6 rad) of the length along the manifold. Returns the
 * worst differences (m). */
static int fig9_check(const tlbf_system *sys, const tlbf_ma_result *res, double worst[2],
                      tlbf_error *err)
{
    const int n = tlbf_system_n(sys), nd = tlbf_system_desc(sys)->n_coords;
    const int swept = tlbf_system_find_coordinate(sys, res->coordinate);
    tlbf_muscle_set *set = NULL;
    tlbf_state *st = NULL;
    int rc = tlbf_muscle_set_create(sys, TLBF_PATHS_ANALYTIC, &set, err);
    if (!rc) rc = tlbf_state_create(sys, &st, err);
    const int r = rc ? 0 : tlbf_muscle_set_count(set);
    double *q = calloc((size_t)n, sizeof *q), *slope = calloc((size_t)n, sizeof *slope),
           *L = calloc((size_t)(r * n) + 1, sizeof *L), *lp = calloc((size_t)r + 1, sizeof *lp),
           *lm = calloc((size_t)r + 1, sizeof *lm), *qd = calloc((size_t)nd, sizeof *qd),
           *sd = calloc((size_t)nd, sizeof *sd);
    if (!rc && (!q || !slope || !L || !lp || !lm || !qd || !sd))
        rc = tlbf_error_set(err, TLBF_ENOMEM, "demo: out of memory");
    worst[0] = worst[1] = 0;
    for (int k = 0; !rc && k < res->n_samples; k += 10) {
        const double h = 1e-6;
        tlbf_state_get_q(sys, st, q);
        for (int pass = 0; !rc && pass < 3; ++pass) {
            q[swept] = res->q[k] + (pass == 1 ? h : pass == 2 ? -h : 0);
            rc = tlbf_state_set_q(sys, st, q, err);
            if (!rc) rc = tlbf_state_assemble(sys, st, err);
            if (!rc && pass == 0) {
                rc = tlbf_muscle_paths(set, st, NULL, L, NULL, err);
                if (!rc) coupling_slopes(sys, st, swept, slope, qd, sd);
            }
            if (!rc && pass) rc = tlbf_muscle_paths(set, st, pass == 1 ? lp : lm, NULL, NULL, err);
        }
        for (int i = 0; !rc && i < res->r; ++i) {
            const int m = tlbf_muscle_set_find(set, res->names[i]);
            double total = 0;
            for (int j = 0; j < n; ++j)
                total += L[m + r * j] * slope[j];
            const double arm = res->moment_arm[k * res->r + i];
            worst[0] = fmax(worst[0], fabs(arm + total));
            worst[1] = fmax(worst[1], fabs(arm + (lp[m] - lm[m]) / (2 * h)));
        }
    }
    free(q);
    free(slope);
    free(L);
    free(lp);
    free(lm);
    free(qd);
    free(sd);
    tlbf_state_free(st);
    tlbf_muscle_set_free(set);
    return rc;
}

/* One Fig. 9 run: the deltoids' sweep over elevation on a variant. */
static int fig9_run(const tlbf_demo_ctx *ctx, const char *path, const char *variant,
                    tlbf_ma_result *res, double worst[2], tlbf_error *err)
{
    tlbf_model_desc d;
    int rc = tlbf_cli_read_model(path, variant, 0, 1, &d, err);
    if (rc) return rc;
    tlbf_system *sys = NULL;
    const int all_muscles = tlbf_ma_keep_muscles(&d, "DELT1,DELT2,DELT3");
    rc = tlbf_cli_build_system(&d, 1, &sys, err);
    const tlbf_ma_options opt = {"shoulder_elv", 0, 150, 150, "DELT1,DELT2,DELT3",
                                 TLBF_PATHS_ANALYTIC, 0, NULL, NULL};
    if (!rc) rc = tlbf_ma_sweep(sys, &opt, variant, res, err);
    if (!rc) rc = fig9_check(sys, res, worst, err);
    if (!rc && ctx->out_dir) {
        char csv[4400];
        snprintf(csv, sizeof csv, "%s/fig9/momentarms_%s.csv", ctx->out_dir, variant);
        rc = tlbf_ma_write_csv(csv, res, err);
    }
    tlbf_system_free(sys);
    d.n_muscles = all_muscles;
    tlbf_model_desc_free(&d);
    return rc;
}

/* Fig. 9 of the chapter (docs/cli.md, "tlbf momentarms"): the deltoids' moment
 * arms about the elevation angle, their isometric forces at full activation
 * and capacities, constrained and simple shoulders overlaid. Checked: the
 * constrained moment arm is the simple partial derivatives combined with the
 * coupling slopes (1e-9 m) and the manifold's finite difference (1e-7 m); no
 * jump without a contact change. */
static int step_fig9(tlbf_demo_ctx *ctx)
{
    char path[4096], dir[4200];
    snprintf(path, sizeof path, "%s/models/shoulder_desapio13.json", ctx->source_dir);
    if (step_file_missing(ctx, "fig9", path)) return 0;
    tlbf_model_desc d;
    tlbf_error err = {0};
    int have = !tlbf_cli_read_model(path, "constrained", 0, 1, &d, &err);
    if (have) {
        have = tlbf_model_find_muscle(&d, "DELT1") >= 0;
        tlbf_model_desc_free(&d);
    }
    json_t *e = json_object();
    json_object_set_new(e, "step", json_string("fig9"));
    json_object_set_new(e, "file", json_string(path));
    if (!have) {
        printf("%s has no deltoids (DELT1): step %s\n", path,
               ctx->explicit_step ? "FAILED (asked for with --only)" : "SKIPPED");
        json_object_set_new(e, "status", json_string(ctx->explicit_step ? "failed" : "skipped"));
        json_array_append_new(ctx->summary, e);
        if (ctx->explicit_step)
            ++ctx->failures;
        else
            ++ctx->skipped;
        return 0;
    }
    if (ctx->out_dir) snprintf(dir, sizeof dir, "%s/fig9", ctx->out_dir);
    if (ctx->out_dir && tlbf_cli_make_dirs(dir)) tlbf_cli_error("demo: cannot create %s", dir);
    static const char *variants[2] = {"constrained", "simple"};
    tlbf_ma_result res[2];
    memset(res, 0, sizeof res);
    int ok = 1;
    json_t *vs = json_array();
    printf("%-12s %14s %14s %7s  (limits 1e-9 m, 1e-7 m, 0)\n", "variant", "|r + L E|",
           "|r + dl/dq FD|", "defects");
    for (int v = 0; v < 2; ++v) {
        double worst[2] = {NAN, NAN};
        if (fig9_run(ctx, path, variants[v], &res[v], worst, &err)) {
            tlbf_cli_report(&err);
            ok = 0;
            continue;
        }
        const int vok = worst[0] <= 1e-9 && worst[1] <= 1e-7 && res[v].n_defects == 0;
        ok &= vok;
        printf("%-12s %14.3e %14.3e %7d  %s\n", variants[v], worst[0], worst[1], res[v].n_defects,
               vok ? "ok" : "FAILED");
        json_t *o = tlbf_ma_summary_json(&res[v]);
        json_object_set_new(o, "max_jacobian_coupling_error", json_real(worst[0]));
        json_object_set_new(o, "max_finite_difference_error", json_real(worst[1]));
        json_array_append_new(vs, o);
    }
    for (int i = 0; ok && i < res[0].r; ++i) {
        double dmax = 0;
        for (int k = 0; k < res[0].n_samples; ++k)
            dmax = fmax(dmax, fabs(res[0].moment_arm[k * res[0].r + i] -
                                   res[1].moment_arm[k * res[1].r + i]));
        printf("%-6s moment arm: max |constrained - simple| %.2f mm\n", res[0].names[i],
               1000 * dmax);
    }
    if (ok && ctx->out_dir) {
        char base[4300];
        snprintf(base, sizeof base, "%s/fig9", dir);
        if (tlbf_ma_plot(base, "Fig. 9: deltoids, constrained (solid) vs simple (dashed)", 2,
                         res, NULL, &err)) {
            tlbf_cli_report(&err);
            ok = 0;
        } else {
            printf("figure: %s.svg, %s.png; tables: %s/momentarms_*.csv\n", base, base, dir);
        }
    }
    json_object_set_new(e, "variants", vs);
    tlbf_ma_result_free(&res[0]);
    tlbf_ma_result_free(&res[1]);
    step_verdict(ctx, e, ok);
    return 0;
}

/* OpenSim's arm26 forward run reproduced (docs/forward.md): joint angles
 * within 0.5 deg RMS and activations within 0.01 RMS of OpenSim's. */
static int step_forward(tlbf_demo_ctx *ctx)
{
    tlbf_demo_forward r;
    tlbf_error err;
    tlbf_error_clear(&err);
    char dir[4096];
    if (ctx->out_dir) snprintf(dir, sizeof dir, "%s/forward", ctx->out_dir);
    int rc = tlbf_demo_forward_run(ctx->data_dir, ctx->out_dir ? dir : NULL, &r, &err);
    json_t *e = json_object();
    json_object_set_new(e, "step", json_string("forward"));
    if (rc == TLBF_EIO && !ctx->explicit_step) {
        printf("%s: SKIPPED\n", err.message);
        ++ctx->skipped;
        json_object_set_new(e, "status", json_string("skipped"));
    } else if (rc) {
        tlbf_cli_report(&err);
        ++ctx->failures;
        json_object_set_new(e, "status", json_string("failed"));
    } else {
        int ok = r.angle_rms_deg[0] < 0.5 && r.angle_rms_deg[1] < 0.5 && r.activation_rms_max < 0.01;
        printf("arm26 forward vs OpenSim (%ld rows, %ld steps, %.2f s): shoulder %.3f deg RMS "
               "(worst %+.3f at t = %.3f), elbow %.3f deg RMS (worst %+.3f at t = %.3f), "
               "activations <= %.1e RMS (%s): %s\n",
               r.rows, r.steps, r.seconds, r.angle_rms_deg[0], r.angle_worst_deg[0],
               r.angle_worst_t[0], r.angle_rms_deg[1], r.angle_worst_deg[1], r.angle_worst_t[1],
               r.activation_rms_max, r.activation_worst_muscle, ok ? "PASS" : "FAIL");
        ok ? ++ctx->passed : ++ctx->failures;
        json_object_set_new(e, "status", json_string(ok ? "passed" : "failed"));
        json_object_set_new(e, "shoulder_rms_deg", json_real(r.angle_rms_deg[0]));
        json_object_set_new(e, "elbow_rms_deg", json_real(r.angle_rms_deg[1]));
        json_object_set_new(e, "activation_rms_max", json_real(r.activation_rms_max));
    }
    json_array_append_new(ctx->summary, e);
    fflush(stdout);
    return 0;
}

/* Static optimization of arm26 against OpenSim's results (docs/static-optimization.md):
 * both runs must meet the 0.01 / 2 N RMS, the physiological one
 * with OpenSim 2's rules (the reference was made by OpenSim 2.3). */
static int step_so(tlbf_demo_ctx *ctx)
{
    char probe[4200];
    snprintf(probe, sizeof probe, "%s/arm26/arm26.osim", ctx->data_dir);
    struct stat sb;
    if (stat(probe, &sb) != 0 && !ctx->explicit_step) {
        /* the reference step already counts the missing folder as skipped */
        printf("%s not found: step not run\n", probe);
        return 0;
    }
    json_t *e = json_object();
    json_object_set_new(e, "step", json_string("so"));
    int ok = 1, broken = 0;
    static const double limits[2][2] = {{0.01, 2.0}, {0.01, 2.0}};
    for (int phys = 0; phys <= 1 && !broken; ++phys) {
        tlbf_so_comparison c;
        tlbf_error err = {0};
        if (tlbf_so_compare_arm26(ctx->data_dir, phys, &c, &err)) {
            tlbf_cli_report(&err);
            ok = 0;
            broken = 1; /* the same error twice says nothing more */
            continue;
        }
        const int pass = c.activation_rms <= limits[phys][0] && c.force_rms <= limits[phys][1];
        ok &= pass;
        printf("arm26 %-16s %d frames: activation RMS vs OpenSim %.4f (%s; limit %g), force RMS "
               "%.3f N (%s; limit %g N)  %s\n",
               phys ? "physiological" : "nonphysiological", c.frames, c.activation_rms,
               c.activation_muscle, limits[phys][0], c.force_rms, c.force_muscle, limits[phys][1],
               pass ? "ok" : "FAILED");
        json_t *r = json_object();
        json_object_set_new(r, "activation_rms", json_real(c.activation_rms));
        json_object_set_new(r, "force_rms", json_real(c.force_rms));
        json_object_set_new(e, phys ? "physiological" : "nonphysiological", r);
    }
    step_verdict(ctx, e, ok);
    return 0;
}

/* Fig. 11 (docs/prediction.md): the shipped scenario's sweep; passes when
 * every unit ran and the minimum moves one way as the load grows. */
static int step_fig11(tlbf_demo_ctx *ctx)
{
    char scenario[4096], dir[4200];
    snprintf(scenario, sizeof scenario, "%s/models/scenarios/fig11.json", ctx->source_dir);
    snprintf(dir, sizeof dir, "%s/fig11", ctx->out_dir ? ctx->out_dir : "/tmp/tlbf-demo");
    if (step_file_missing(ctx, "fig11", scenario)) return 0;
    int monotonic = 0;
    int code = tlbf_cli_posture_run(scenario, dir, 0, 1, ctx->out_dir != NULL, 1, &monotonic);
    int ok = code == 0 && monotonic;
    printf("the minimizing swivel angle %s with the load: step %s\n",
           monotonic ? "moves one way" : "does NOT move one way", ok ? "passed" : "FAILED");
    json_t *e = json_object();
    json_object_set_new(e, "step", json_string("fig11"));
    json_object_set_new(e, "file", json_string(scenario));
    step_verdict(ctx, e, ok);
    return 0;
}

/* Fig. 8 and a strip of the Fig. 7 motion, rendered (cli/demo_views.c, docs/views.md). */
static int step_fig8(tlbf_demo_ctx *ctx)
{
    json_t *e = json_object();
    const int rc = tlbf_demo_views(ctx->source_dir, ctx->data_dir, ctx->out_dir, e);
    if (rc == 2) { /* not run, as step fig7 on a private source tree */
        json_decref(e);
        ctx->failures += ctx->explicit_step;
        return 0;
    }
    json_array_append_new(ctx->summary, e);
    if (rc == 0)
        ++ctx->passed;
    else
        ++ctx->failures;
    return 0;
}

/* The demo's steps, in order. To add one: write `static int step_x(tlbf_demo_ctx *)`
 * above and append a row here. */
static const tlbf_demo_step demo_steps[] = {
    {"models", "shipped models (models/*.json, every variant): summary and self-check",
     step_shipped_models},
    {"reference", "OpenSim reference models (TLBF_REFERENCE_DATA): summary and self-check",
     step_reference_models},
    {"fig7", "Fig. 7: humeral pointing on the constrained and simple shoulders (docs/control.md)",
     step_fig7},
    {"fig7_muscles", "Fig. 7's pointing driven by the 20 shoulder muscles, law (45) (docs/control.md)",
     step_fig7_muscles},
    {"qp", "activation QPs: sphere method vs Ipopt vs the active-set reference (docs/qp.md)",
     step_qp},
    {"fig9", "Fig. 9: deltoid moment arms, forces and capacities, constrained vs simple",
     step_fig9},
    {"forward", "OpenSim's arm26 forward run reproduced by tlbf forward (docs/forward.md)",
     step_forward},
    {"so", "static optimization of arm26 vs OpenSim's (docs/static-optimization.md)", step_so},
    {"fig11", "Fig. 11: effort along the self-motion manifold, hand loads 0-3 kg (docs/prediction.md)",
     step_fig11},
    {"fig8", "Fig. 8 and the Fig. 7 motion as pictures: bones, paths, wraps (docs/views.md)",
     step_fig8},
};

/* ----------------------------------------------------------------- main */

static void help(void)
{
    printf("usage: tlbf demo [--out DIR] [--only STEP] [--samples N] [--seed S]\n\n"
           "The main job: runs every demo step and exits non-zero if a check fails.\n"
           "  --out DIR     write per-model info/check JSON and demo_summary.json there\n"
           "  --only STEP   run one step\n"
           "  --samples N   random states per self-check (default 10)\n"
           "  --seed S      random seed of the self-checks (default 1)\n\n"
           "steps:\n");
    for (size_t i = 0; i < sizeof demo_steps / sizeof demo_steps[0]; ++i)
        printf("  %-10s %s\n", demo_steps[i].name, demo_steps[i].title);
    printf("\nReference data: TLBF_REFERENCE_DATA, default <source>/../shared/data.\n");
}

int tlbf_cmd_demo(int argc, char **argv)
{
    tlbf_cli_option o[] = {
        {"--out", 1, NULL}, {"--only", 1, NULL}, {"--samples", 1, NULL}, {"--seed", 1, NULL}};
    const char *pos[1];
    int npos = 0, rc;
    if (tlbf_cli_begin(argc, argv, o, 4, pos, 0, 0, &npos, help, NULL, &rc)) return rc;
    tlbf_demo_ctx ctx;
    memset(&ctx, 0, sizeof ctx);
    tlbf_check_defaults(&ctx.check);
    if (tlbf_cli_check_options(&ctx.check, o[3].value, o[2].value, NULL, NULL, NULL, NULL, NULL,
                               NULL))
        return TLBF_EXIT_USAGE;
    ctx.source_dir = tlbf_cli_source_dir();
    static char data[4096];
    const char *env = getenv("TLBF_REFERENCE_DATA");
    if (env && *env)
        snprintf(data, sizeof data, "%s", env);
    else
        snprintf(data, sizeof data, "%s/../shared/data", ctx.source_dir);
    ctx.data_dir = data;
    ctx.out_dir = o[0].value;
    if (ctx.out_dir && tlbf_cli_make_dirs(ctx.out_dir)) {
        tlbf_cli_error("demo: cannot create output folder %s: %s", ctx.out_dir, strerror(errno));
        return TLBF_EXIT_FAIL;
    }
    const size_t n_steps = sizeof demo_steps / sizeof demo_steps[0];
    if (o[1].value) {
        size_t k = 0;
        while (k < n_steps && strcmp(demo_steps[k].name, o[1].value))
            ++k;
        if (k == n_steps) {
            tlbf_cli_error("demo: unknown step '%s' (see 'tlbf demo --help')", o[1].value);
            return TLBF_EXIT_USAGE;
        }
    }
    ctx.explicit_step = o[1].value != NULL;
    ctx.summary = json_array();
    printf("tlbf demo: source %s, reference data %s%s%s\n", ctx.source_dir, ctx.data_dir,
           ctx.out_dir ? ", output " : "", ctx.out_dir ? ctx.out_dir : "");
    for (size_t k = 0; k < n_steps; ++k) {
        if (o[1].value && strcmp(demo_steps[k].name, o[1].value)) continue;
        printf("\n#### step %s: %s\n", demo_steps[k].name, demo_steps[k].title);
        fflush(stdout);
        if (demo_steps[k].run(&ctx)) ++ctx.failures;
    }
    printf("\ntlbf demo: %d passed, %d failed, %d skipped\n", ctx.passed, ctx.failures,
           ctx.skipped);
    if (ctx.out_dir) {
        json_t *top = json_object();
        json_object_set_new(top, "passed", json_integer(ctx.passed));
        json_object_set_new(top, "failed", json_integer(ctx.failures));
        json_object_set_new(top, "skipped", json_integer(ctx.skipped));
        json_object_set_new(top, "models", ctx.summary);
        ctx.summary = NULL;
        char path[4096];
        snprintf(path, sizeof path, "%s/demo_summary.json", ctx.out_dir);
        if (json_dump_file(top, path, JSON_INDENT(2) | JSON_REAL_PRECISION(10)))
            tlbf_cli_error("demo: cannot write %s", path);
        else
            printf("wrote %s\n", path);
        json_decref(top);
    }
    json_decref(ctx.summary);
    return ctx.failures ? TLBF_EXIT_FAIL : TLBF_EXIT_OK;
}
