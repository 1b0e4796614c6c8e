/* cmd_simulate.c - `tlbf simulate MODEL [--duration T] [--accuracy A] --out FILE.sto`:
 * forward simulation without actuation, written as an OpenSim 4 states file
 * (/jointset/<joint>/<coord>/value and /speed columns, radians).
 *
 * A JSON file that is a control scenario (a top-level "scenario", "task" or
 * "tasks" key) goes to simulate_scenario() instead: the one place where the
 * closed-loop branch plugs in. */
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "load_model.h"
#include "tlbf_control.h"
#include "tlbf_io.h"

static void help(void)
{
    printf("usage: tlbf simulate MODEL --out FILE.sto [--duration T] [--accuracy A]\n"
           "                     [--interval DT] [--variant NAME] [--strict]\n\n"
           "Forward simulation of a model without actuation (gravity only), from its default\n"
           "state (coordinates at their default values, dependent ones assembled from the\n"
           "couplings), integrated by Simbody's Runge-Kutta-Merson with constraint projection.\n"
           "Results are written in OpenSim's states format: one /jointset/<joint>/<coord>/value\n"
           "and one .../speed column per coordinate (inDegrees=no), locked coordinates at\n"
           "their values.\n\n"
           "  --out FILE.sto   output file (required)\n"
           "  --duration T     simulated time in s (default 1)\n"
           "  --accuracy A     integrator relative accuracy (default 1e-8)\n"
           "  --interval DT    reporting interval in s (default 0.01)\n"
           "  --variant NAME   variant of a native file\n"
           "  --strict         .osim: unsupported elements are errors\n"
           "  --max-steps N    stop after N integrator steps (default %ld)\n"
           "  --max-rows N     stop after N output rows (default %ld)\n"
           "  --max-wall-seconds S  stop after S seconds of wall time (default %g)\n\n"
           "A control scenario (JSON with a \"scenario\", \"task\" or \"tasks\" key) is run as\n"
           "a closed-loop simulation instead (docs/control.md): --out DIR is then the results\n"
           "folder; --duration, --accuracy, --interval and --variant override the scenario's\n"
           "values; --no-plots skips the SVG/PNG figures.\n\n"
           "A run that meets a --max-* bound stops with exit status 1, keeps the rows written so\n"
           "far and says which bound it met (docs/limits.md). Runs longer than a few seconds\n"
           "report their progress on stderr.\n",
           TLBF_DEFAULT_MAX_STEPS, TLBF_DEFAULT_MAX_ROWS, TLBF_DEFAULT_MAX_WALL_SECONDS);
}

/* Progress of a long run on stderr (the library reports, the CLI prints). */
static void print_progress(void *user, const tlbf_progress *p)
{
    (void)user;
    char line[256];
    tlbf_progress_format(p, line, sizeof line);
    fprintf(stderr, "tlbf: progress: %s\n", line);
}

/* Wall seconds between progress reports: the first comes after this long,
 * so a run of a few seconds prints none. */
#define PROGRESS_INTERVAL_SECONDS 2.0

/* 1 if path is a JSON file whose top level is an object with a scenario key. */
static int is_scenario(const char *path)
{
    size_t len = strlen(path);
    if (len < 5 || strcmp(path + len - 5, ".json")) return 0;
    json_error_t je;
    json_t *root = json_load_file(path, 0, &je);
    int yes = json_is_object(root) &&
        (json_object_get(root, "scenario") || json_object_get(root, "task") ||
         json_object_get(root, "tasks"));
    json_decref(root);
    return yes;
}

/* The options of both branches, parsed once by tlbf_cmd_simulate. */
enum {
    OUT,
    DURATION,
    ACCURACY,
    INTERVAL,
    VARIANT,
    STRICT,
    NOPLOTS,
    MAXSTEPS,
    MAXROWS,
    MAXWALL,
    NOPT
};

/* --max-steps, --max-rows, --max-wall-seconds (positive; absent: 0, the
 * defaults) and the progress printer. Returns TLBF_EXIT_USAGE on a bad value. */
static int parse_limits(const tlbf_cli_option *o, tlbf_run_limits *lim)
{
    memset(lim, 0, sizeof *lim);
    lim->progress = print_progress;
    lim->progress_interval = PROGRESS_INTERVAL_SECONDS;
    if (o[MAXSTEPS].value &&
        (tlbf_cli_int("--max-steps", o[MAXSTEPS].value, &lim->max_steps) || lim->max_steps < 1))
        return tlbf_cli_error("simulate: --max-steps must be a positive integer"), TLBF_EXIT_USAGE;
    if (o[MAXROWS].value &&
        (tlbf_cli_int("--max-rows", o[MAXROWS].value, &lim->max_rows) || lim->max_rows < 1))
        return tlbf_cli_error("simulate: --max-rows must be a positive integer"), TLBF_EXIT_USAGE;
    if (o[MAXWALL].value &&
        (tlbf_cli_double("--max-wall-seconds", o[MAXWALL].value, &lim->max_wall_seconds) ||
         !(lim->max_wall_seconds > 0)))
        return tlbf_cli_error("simulate: --max-wall-seconds must be a positive number"),
               TLBF_EXIT_USAGE;
    return 0;
}

/* A number option in (0, hi] (lo == 0) or [lo, hi]; TLBF_EXIT_USAGE (with a
 * message naming the range) otherwise. */
static int range_option(const char *name, const char *text, double lo, double hi, const char *unit,
                        double *out)
{
    double v = 0;
    if (tlbf_cli_double(name, text, &v)) return TLBF_EXIT_USAGE;
    if (lo == 0 ? !(v > 0 && v <= hi) : !(v >= lo && v <= hi)) {
        tlbf_cli_error(
            "simulate: %s %s is outside the accepted range %s%g, %g]%s%s (docs/limits.md)", name,
            text, lo == 0 ? "(" : "[", lo, hi, unit[0] ? " " : "", unit);
        return TLBF_EXIT_USAGE;
    }
    *out = v;
    return 0;
}

/* Muscle actuation (docs/control.md): whether, when and by how much the
 * muscles fell short of the law (45), and what the reserves did. */
static void print_muscle_actuation(const tlbf_variant_result *r)
{
    if (r->n_muscles == 0 || r->n_samples == 0) return;
    printf("  %s: %d muscles, %ld activation QPs, activations in [%.4g, %.4g]; ", r->variant,
           r->n_muscles, r->qp_solves, r->min_activation, r->max_activation);
    if (r->path_unsolved)
        printf("%ld evaluations left out a muscle whose path did not solve (first %s at t = "
               "%.4g s); ",
               r->path_unsolved, r->path_unsolved_muscle, r->path_unsolved_first_t);
    if (r->qp_infeasible == 0) {
        printf("the muscles realized f* at every evaluation (max |task accel error| %.3g)\n",
               r->max_task_accel_error_feasible);
        return;
    }
    printf("the muscles fell short of (45) at %ld evaluations between t = %.4g and %.4g s, by up "
           "to %.4g N m at t = %.4g s; the reserves covered %ld of them (max %.4g N m), %ld "
           "were left unmet\n",
           r->qp_infeasible, r->first_infeasible_t, r->last_infeasible_t,
           r->max_infeasible_residual, r->max_infeasible_residual_t, r->qp_reserve_used,
           r->max_reserve_force, r->qp_unmet);
}

/* The closed-loop branch: task-level control scenarios (docs/control.md).
 * Options: --out DIR (required), --duration T, --accuracy A, --interval DT and
 * --variant NAME override the scenario's values; --no-plots skips the figures
 * (--strict is for the model branch). */
static int simulate_scenario(const char *path, const tlbf_cli_option *o)
{
    if (!o[OUT].value) {
        tlbf_cli_error("simulate: %s is a control scenario: --out DIR (the results folder) is "
                       "required",
                       path);
        return TLBF_EXIT_USAGE;
    }
    tlbf_scenario sc;
    tlbf_error err = {0};
    if (tlbf_scenario_read(path, &sc, &err)) return tlbf_cli_report(&err);
    tlbf_scenario_options so = {o[OUT].value, o[NOPLOTS].value != NULL, 0.0};
    tlbf_run_limits lim;
    int usage = parse_limits(o, &lim);
    if (!usage && o[DURATION].value)
        usage =
            range_option("--duration", o[DURATION].value, 0, TLBF_MAX_DURATION, "s", &so.duration);
    if (!usage && o[ACCURACY].value)
        usage = range_option("--accuracy", o[ACCURACY].value, TLBF_SCENARIO_MIN_ACCURACY, 0.5, "",
                             &sc.integrator.accuracy);
    if (!usage && o[INTERVAL].value)
        usage = range_option("--interval", o[INTERVAL].value, TLBF_SCENARIO_MIN_INTERVAL,
                             TLBF_MAX_DURATION, "s", &sc.output_interval);
    if (!usage && o[VARIANT].value) {
        char *name = tlbf_strdup(o[VARIANT].value);
        if (name) {
            for (int i = 0; i < sc.n_variants; ++i)
                free(sc.variants[i]);
            sc.variants[0] = name;
            sc.n_variants = 1;
        }
    }
    if (usage) {
        tlbf_scenario_free(&sc);
        return usage;
    }
    tlbf_scenario_result res;
    int rc = tlbf_scenario_run_limited(&sc, &so, &lim, &res, &err);
    if (res.n_variants > 0 && res.v && res.v[0].n_samples > 0) {
        printf("scenario %s (%s): %g s, integrator accuracy %g, control %s\n", sc.name, path,
               so.duration > 0 ? so.duration : sc.duration, sc.integrator.accuracy,
               sc.control_rate > 0 ? "at a fixed rate (zero-order hold)"
                                   : "at every dynamics evaluation");
        printf("  %-12s %6s %6s %8s %8s %11s %12s %11s %8s\n", "variant", "n", "m_C", "steps",
               "evals", "cf error", "max|S_p tau|", "max|phi|", "RTF");
        for (int i = 0; i < res.n_variants; ++i) {
            const tlbf_variant_result *r = &res.v[i];
            if (r->n_samples == 0) continue;
            printf("  %-12s %6d %6d %8ld %8ld %11.3e %12.3e %11.3e %8.1f%s\n", r->variant, r->n,
                   r->mc, r->steps, r->evaluations, r->max_closed_form_error, r->max_passive_torque,
                   r->max_constraint_error, r->real_time_factor, r->status ? "  STOPPED" : "");
        }
        for (int i = 0; i < res.n_variants; ++i)
            print_muscle_actuation(&res.v[i]);
        for (int i = 1; i < res.n_variants && res.max_dtau; ++i)
            for (int j = 0; j < res.n_compare; ++j)
                printf("  tau %-16s max |%s| %9.4f  max |%s| %9.4f  max |difference| %9.4f N m\n",
                       sc.figure_torques[j], res.v[0].variant, res.max_tau[j], res.v[i].variant,
                       res.max_tau[i * res.n_compare + j], res.max_dtau[i * res.n_compare + j]);
        printf("wrote %s (per variant: _q/_u/_task/_tau/_lambda/_checks .sto%s; summary.json%s)\n",
               so.out_dir, so.no_plots || !sc.plots ? "" : ", _response .svg/.png",
               sc.figure_name && !so.no_plots && sc.plots ? ", the overlay figure" : "");
    }
    int code = rc ? tlbf_cli_report(&err) : TLBF_EXIT_OK;
    tlbf_scenario_result_free(&res);
    tlbf_scenario_free(&sc);
    return code;
}

/* ------------------------------------------------------ model simulation */

typedef struct sim_options {
    double duration, accuracy, interval;
    const char *out;
    tlbf_run_limits limits;
} sim_options;

static int write_row(tlbf_sto_writer *w, const tlbf_system *sys, tlbf_state *st, double *qd,
                     double *ud, double *row, tlbf_error *err)
{
    int nd = tlbf_system_desc(sys)->n_coords;
    tlbf_state_desc_q(sys, st, qd, ud);
    for (int i = 0; i < nd; ++i) {
        row[2 * i] = qd[i];
        row[2 * i + 1] = ud[i];
    }
    return tlbf_sto_writer_row(w, tlbf_state_get_time(sys, st), row, err);
}

static int simulate_model(const char *path, const tlbf_model_desc *d, const sim_options *so)
{
    tlbf_system *sys = NULL;
    tlbf_state *st = NULL;
    tlbf_integrator *it = NULL;
    tlbf_error err = {0};
    tlbf_sto_writer w;
    memset(&w, 0, sizeof w);
    int nd = d->n_coords, ok_writer = 0;
    char **labels = calloc(2 * (size_t)nd + 1, sizeof *labels);
    double *qd = calloc((size_t)nd + 1, sizeof *qd), *ud = calloc((size_t)nd + 1, sizeof *ud);
    double *row = calloc(2 * (size_t)nd + 1, sizeof *row);
    int rc = labels && qd && ud && row ? 0 : tlbf_error_set(&err, TLBF_ENOMEM, "out of memory");
    for (int i = 0; !rc && i < nd; ++i) {
        const char *jn = d->joints[d->coords[i].joint].name, *cn = d->coords[i].name;
        size_t len = strlen(jn) + strlen(cn) + 32;
        labels[2 * i] = malloc(len);
        labels[2 * i + 1] = malloc(len);
        if (!labels[2 * i] || !labels[2 * i + 1]) {
            rc = tlbf_error_set(&err, TLBF_ENOMEM, "out of memory");
            break;
        }
        snprintf(labels[2 * i], len, "/jointset/%s/%s/value", jn, cn);
        snprintf(labels[2 * i + 1], len, "/jointset/%s/%s/speed", jn, cn);
    }
    if (!rc) rc = tlbf_cli_build_system(d, 0, &sys, &err);
    if (!rc) rc = tlbf_state_create(sys, &st, &err);
    tlbf_sb_integrator_options io = {so->accuracy, 0.0, 0.0};
    if (!rc) rc = tlbf_integrator_create(sys, st, &io, NULL, NULL, &it, &err);
    tlbf_run_limits lim = so->limits;
    tlbf_run_limits_resolve(&lim);
    if (!rc) rc = tlbf_integrator_set_limits(it, &lim, path, so->duration, &err);
    if (!rc) {
        rc = tlbf_sto_writer_open(&w, so->out, d->name && d->name[0] ? d->name : "states", 2 * nd,
                                  (const char *const *)labels, 0, &err);
        ok_writer = !rc;
    }
    if (!rc) rc = write_row(&w, sys, st, qd, ud, row, &err);
    long n_out = (long)ceil(so->duration / so->interval - 1e-9);
    for (long k = 1; !rc && k <= n_out; ++k) {
        /* round to 1e-12 s so 3 x 0.01 is written as 0.03 */
        double t = k == n_out ? so->duration : round(k * so->interval * 1e12) / 1e12;
        if (k >= lim.max_rows)
            rc = tlbf_error_set(&err, TLBF_EMAXITER,
                                "%s: the output row limit of %ld rows was reached at t = %.6g of "
                                "%.6g s (raise it with --max-rows N; docs/limits.md)",
                                path, lim.max_rows, tlbf_state_get_time(sys, st), so->duration);
        if (!rc) rc = tlbf_integrator_step_to(it, t, &err);
        if (!rc) rc = write_row(&w, sys, st, qd, ud, row, &err);
    }
    if (rc == TLBF_EMAXITER && ok_writer) {
        char msg[TLBF_ERROR_MESSAGE_SIZE];
        snprintf(msg, sizeof msg, "%s", err.message);
        tlbf_error_set(&err, rc, "%.700s; the rows up to t = %.6g s are kept in %.200s", msg,
                       tlbf_state_get_time(sys, st), so->out);
    }
    long steps = 0, evals = 0;
    if (it) tlbf_integrator_stats(it, &steps, &evals);
    if (ok_writer) {
        tlbf_error cerr = {0};
        int crc = tlbf_sto_writer_close(&w, &cerr);
        if (!rc && crc) {
            rc = crc;
            err = cerr;
        }
    }
    int code = TLBF_EXIT_OK;
    if (rc) {
        if (!strstr(err.message, path) && !strstr(err.message, so->out))
            tlbf_error_prefix(&err, "%s: ", path);
        code = tlbf_cli_report(&err);
    } else {
        printf("simulated %s for %g s (%ld steps, %ld dynamics evaluations); wrote %s "
               "(%ld rows, %d coordinates)\n",
               d->name, so->duration, steps, evals, so->out, n_out + 1, nd);
    }
    tlbf_integrator_free(it);
    tlbf_state_free(st);
    tlbf_system_free(sys);
    for (int i = 0; labels && i < 2 * nd; ++i)
        free(labels[i]);
    free(labels);
    free(qd);
    free(ud);
    free(row);
    return code;
}

int tlbf_cmd_simulate(int argc, char **argv)
{
    tlbf_cli_option o[NOPT] = {{"--out", 1, NULL},      {"--duration", 1, NULL},
                               {"--accuracy", 1, NULL}, {"--interval", 1, NULL},
                               {"--variant", 1, NULL},  {"--strict", 0, NULL},
                               {"--no-plots", 0, NULL}, {"--max-steps", 1, NULL},
                               {"--max-rows", 1, NULL}, {"--max-wall-seconds", 1, NULL}};
    const char *pos[1];
    int npos = 0, rc;
    if (tlbf_cli_begin(argc, argv, o, NOPT, pos, 1, 1, &npos, help,
                       "simulate: expected one MODEL argument (see 'tlbf simulate --help')", &rc))
        return rc;
    if (is_scenario(pos[0])) return simulate_scenario(pos[0], o);

    sim_options so = {1.0, 1e-8, 0.01, o[OUT].value, {0}};
    if ((rc = parse_limits(o, &so.limits))) return rc;
    if ((o[DURATION].value && tlbf_cli_double("--duration", o[DURATION].value, &so.duration)) ||
        (o[ACCURACY].value && tlbf_cli_double("--accuracy", o[ACCURACY].value, &so.accuracy)) ||
        (o[INTERVAL].value && tlbf_cli_double("--interval", o[INTERVAL].value, &so.interval)))
        return TLBF_EXIT_USAGE;
    if (!so.out) {
        tlbf_cli_error("simulate: --out FILE.sto is required");
        return TLBF_EXIT_USAGE;
    }
    if (tlbf_same_file(pos[0], so.out)) {
        tlbf_cli_error("simulate: --out %s is the model file %s itself: writing the states "
                       "would overwrite it; choose another output file",
                       so.out, pos[0]);
        return TLBF_EXIT_USAGE;
    }
    if (!(so.duration > 0) || !(so.accuracy > 0) || !(so.interval > 0)) {
        tlbf_cli_error("simulate: --duration, --accuracy and --interval must be positive");
        return TLBF_EXIT_USAGE;
    }
    if (!(so.accuracy >= TLBF_SCENARIO_MIN_ACCURACY && so.accuracy <= 0.5)) {
        tlbf_cli_error("simulate: --accuracy %g is outside the accepted range [%g, 0.5] "
                       "(docs/limits.md)",
                       so.accuracy, TLBF_SCENARIO_MIN_ACCURACY);
        return TLBF_EXIT_USAGE;
    }
    if (so.duration > TLBF_MAX_DURATION) {
        tlbf_cli_error("simulate: --duration %g s is outside the accepted range (0, %g] s "
                       "(docs/limits.md)",
                       so.duration, TLBF_MAX_DURATION);
        return TLBF_EXIT_USAGE;
    }
    if (so.duration / so.interval > 1e7) {
        tlbf_cli_error("simulate: --duration / --interval gives more than 1e7 rows");
        return TLBF_EXIT_USAGE;
    }
    tlbf_model_desc d;
    if (tlbf_cli_load_model(pos[0], o[VARIANT].value, o[STRICT].value != NULL, 0, &d))
        return TLBF_EXIT_FAIL;
    /* messages of the compiler and the run name the model file as given */
    free(d.source);
    d.source = tlbf_strdup(pos[0]);
    int code = simulate_model(pos[0], &d, &so);
    tlbf_model_desc_free(&d);
    return code;
}
