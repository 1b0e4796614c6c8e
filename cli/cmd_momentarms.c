/* cmd_momentarms.c - `tlbf momentarms MODEL --coord NAME --from DEG --to DEG
 * --steps N ... --out DIR`: a sweep of one coordinate with each muscle's
 * length, moment arm (along the constraint manifold), isometric force and
 * capacity, one CSV per variant, a JSON summary with the moment-arm jumps
 * and the Fig. 9 plot (docs/cli.md, "tlbf momentarms"). */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "fit_wraps.h"
#include "load_model.h"
#include "momentarm_sweep.h"

#define MAX_SET 64
#define MAX_VARIANTS 8

static void help(void)
{
    printf(
        "usage: tlbf momentarms MODEL --coord NAME --from DEG --to DEG --steps N --out DIR\n"
        "                       [--muscles LIST] [--variant V[,V2...]] [--paths analytic|simbody]\n"
        "                       [--set COORD=VALUE ...] [--no-plot] [--strict]\n"
        "                       [--fit-wraps FILE]\n\n"
        "Sweep coordinate NAME from DEG to DEG in N steps (N + 1 samples) and write, per\n"
        "variant, DIR/momentarms_<variant>.csv (DIR/momentarms.csv without --variant):\n"
        "NAME_deg and NAME_rad, then per muscle M: M_length (m), M_moment_arm (m, about\n"
        "NAME; along the constraint manifold for a constrained model), M_isometric_force\n"
        "(N, full activation, rigid tendon, at rest), M_capacity (N m, moment arm times\n"
        "isometric force) and M_contact_<WRAP> (1 while the path touches that wrap).\n"
        "Also DIR/momentarms_summary.json (the moment-arm jumps, each with whether a wrap\n"
        "touched or left there) and DIR/momentarms.svg, .png (Fig. 9 style: moment arms,\n"
        "isometric forces and capacities, one line style per variant).\n\n"
        "  --coord NAME       the swept coordinate: rotational, unlocked, independent\n"
        "  --from, --to DEG   sweep range in degrees\n"
        "  --steps N          intervals (1 .. 1000000)\n"
        "  --muscles LIST     comma-separated muscle names (default: all; plot: first 10)\n"
        "  --variant V,V2     variants of a native file, overlaid in the plot\n"
        "  --paths ENGINE     analytic (default, OpenSim's wrapping) or simbody (CablePath)\n"
        "  --set COORD=VALUE  hold an independent coordinate at VALUE (degrees, metres for a\n"
        "                     translation); repeatable; the rest stay at their defaults\n"
        "  --out DIR          output folder (created)\n"
        "  --no-plot          write no figure\n"
        "  --strict           .osim: unsupported elements are errors, not notes\n"
        "  --fit-wraps FILE   also sweep with the wrap objects of FILE (tlbf mesh fit --out)\n"
        "                     in place of the model's own of the same name (or of their\n"
        "                     \"replaces\" name): DIR/momentarms[_V]_fitted.csv, the two\n"
        "                     overlaid in the plot, their difference in\n"
        "                     DIR/momentarms_fit_difference.svg, .png and the summary\n\n"
        "Dependent coordinates follow their couplings; jumps in a moment arm are printed\n"
        "as notes on stderr.\n");
}

/* Pull every "--set X" / "--set=X" out of argv into sets[]; the rest stays
 * for tlbf_cli_begin. Returns the count or -1 (message printed). */
static int take_sets(int *argc, char **argv, const char **sets)
{
    int n = 0, out = 1;
    for (int i = 1; i < *argc; ++i) {
        const char *value = NULL;
        if (!strcmp(argv[i], "--set")) {
            if (i + 1 >= *argc) {
                tlbf_cli_error("momentarms: option --set needs a value COORD=VALUE");
                return -1;
            }
            value = argv[++i];
        } else if (!strncmp(argv[i], "--set=", 6)) {
            value = argv[i] + 6;
        } else {
            argv[out++] = argv[i];
            continue;
        }
        if (n == MAX_SET) {
            tlbf_cli_error("momentarms: more than %d --set options", MAX_SET);
            return -1;
        }
        sets[n++] = value;
    }
    *argc = out;
    return n;
}

/* "COORD=VALUE" into names (copied into buf) and values. */
static int parse_sets(int n, const char **sets, char (*buf)[256], const char **names,
                      double *values)
{
    for (int k = 0; k < n; ++k) {
        const char *eq = strchr(sets[k], '=');
        if (!eq || eq == sets[k] || (size_t)(eq - sets[k]) >= 256) {
            tlbf_cli_error("momentarms: --set '%s' is not COORD=VALUE", sets[k]);
            return TLBF_EXIT_USAGE;
        }
        snprintf(buf[k], 256, "%.*s", (int)(eq - sets[k]), sets[k]);
        names[k] = buf[k];
        if (tlbf_cli_double("--set", eq + 1, &values[k])) return TLBF_EXIT_USAGE;
    }
    return 0;
}

/* The jumps as notes: genuine contact changes and defects alike. */
static void print_jumps(const tlbf_ma_result *res)
{
    for (int j = 0; j < res->n_stored; ++j) {
        const tlbf_moment_arm_jump *jp = &res->jumps[j];
        const double to_deg = 180.0 / 3.14159265358979323846;
        tlbf_cli_note("%s%s%smoment arm of %s jumps from %.4f to %.4f mm between %s = %.4f and "
                      "%.4f deg (%s)",
                      res->variant[0] ? "variant " : "", res->variant, res->variant[0] ? ": " : "",
                      res->names[jp->muscle], 1000 * jp->before, 1000 * jp->after, res->coordinate,
                      res->q[jp->step - 1] * to_deg, res->q[jp->step] * to_deg,
                      jp->contact_changed ? "a wrap touched or left there"
                                          : "no contact changed: a path defect");
    }
    if (res->n_jumps > res->n_stored)
        tlbf_cli_note("... and %d more jumps (not listed)", res->n_jumps - res->n_stored);
    for (int j = 0; j < res->n_length_stored; ++j) {
        const tlbf_moment_arm_jump *jp = &res->length_jumps[j];
        const double to_deg = 180.0 / 3.14159265358979323846;
        tlbf_cli_note("%s%s%slength of %s jumps from %.6f to %.6f m between %s = %.4f and %.4f "
                      "deg (%s)",
                      res->variant[0] ? "variant " : "", res->variant, res->variant[0] ? ": " : "",
                      res->names[jp->muscle], jp->before, jp->after, res->coordinate,
                      res->q[jp->step - 1] * to_deg, res->q[jp->step] * to_deg,
                      jp->contact_changed ? "at a contact change: a wrap engaged or released "
                                            "at a finite depth, as OpenSim's quadrant and "
                                            "range rules do"
                                          : "no contact changed: a path defect");
    }
}

/* A sweep beyond the coordinate's range is allowed (paths are geometry
 * there too) but said, since the model's data are meant for the range. */
static void note_range(const tlbf_model_desc *d, const tlbf_ma_options *opt)
{
    const int c = tlbf_model_find_coordinate(d, opt->coordinate);
    const double to_deg = 180.0 / 3.14159265358979323846, eps = 1e-6; /* deg: files round */
    const double lo = d->coords[c].range[0] * to_deg, hi = d->coords[c].range[1] * to_deg;
    const double a = opt->from_deg < opt->to_deg ? opt->from_deg : opt->to_deg;
    const double b = opt->from_deg < opt->to_deg ? opt->to_deg : opt->from_deg;
    if (a < lo - eps || b > hi + eps)
        tlbf_cli_note("momentarms: the sweep %.6g .. %.6g deg leaves the range [%.6g, %.6g] deg "
                      "of coordinate '%s'",
                      a, b, lo, hi, opt->coordinate);
}

/* One variant: load, compile, check the options, sweep, write the CSV. */
static int run_variant(const char *model, const char *variant, int strict,
                       const tlbf_ma_options *opt, const char *out_dir, tlbf_ma_result *res,
                       json_t *runs, const char *fit_wraps)
{
    tlbf_model_desc d;
    if (tlbf_cli_load_model(model, variant, strict, 0, &d)) return TLBF_EXIT_FAIL;
    tlbf_system *sys = NULL;
    tlbf_error err = {0};
    int code = TLBF_EXIT_OK;
    /* with --fit-wraps, the run's label (CSV name, legend) says so */
    char fitted_label[160];
    if (fit_wraps) {
        if (tlbf_cli_apply_fit_wraps(&d, fit_wraps, &err)) {
            tlbf_model_desc_free(&d);
            return tlbf_cli_report(&err);
        }
        snprintf(fitted_label, sizeof fitted_label, "%s%sfitted", variant ? variant : "",
                 variant ? "_" : "");
        variant = fitted_label;
    }
    const int all_muscles = tlbf_ma_keep_muscles(&d, opt->muscles);
    if (tlbf_cli_build_system(&d, 0, &sys, &err)) {
        tlbf_error_prefix(&err, "%s: ", model);
        code = tlbf_cli_report(&err);
    } else if (tlbf_ma_check_options(sys, opt, &err)) {
        tlbf_cli_error("momentarms: %s", err.message);
        code = TLBF_EXIT_USAGE;
    } else if (note_range(&d, opt), tlbf_ma_sweep(sys, opt, variant, res, &err)) {
        code = tlbf_cli_report(&err);
    } else {
        char path[4300];
        snprintf(path, sizeof path, "%s/momentarms%s%s.csv", out_dir, variant ? "_" : "",
                 variant ? variant : "");
        if (tlbf_ma_write_csv(path, res, &err)) {
            code = tlbf_cli_report(&err);
        } else {
            printf("wrote %s (%d samples, %d muscles, %d moment-arm jumps, %d without a contact "
                   "change, %d length jumps)\n",
                   path, res->n_samples, res->r, res->n_jumps, res->n_defects, res->n_length_jumps);
            print_jumps(res);
            if (res->n_force_failures)
                tlbf_cli_note("%d isometric forces could not be evaluated (nan in the CSV); the "
                              "first: %s",
                              res->n_force_failures, res->force_message);
            json_t *j = tlbf_ma_summary_json(res);
            json_object_set_new(j, "csv", json_string(path));
            json_array_append_new(runs, j);
        }
    }
    tlbf_system_free(sys);
    d.n_muscles = all_muscles;
    tlbf_model_desc_free(&d);
    return code;
}

static int write_summary(const char *out_dir, const char *model, const tlbf_ma_options *opt,
                         json_t *runs)
{
    json_t *top = json_object();
    json_object_set_new(top, "model", json_string(model));
    json_object_set_new(top, "coordinate", json_string(opt->coordinate));
    json_object_set_new(top, "paths", json_string(tlbf_path_engine_name(opt->engine)));
    json_object_set_new(top, "steps", json_integer(opt->steps));
    json_object_set(top, "runs", runs);
    char path[4300];
    snprintf(path, sizeof path, "%s/momentarms_summary.json", out_dir);
    int rc = json_dump_file(top, path, JSON_INDENT(2) | JSON_REAL_PRECISION(10));
    json_decref(top);
    if (rc) return tlbf_cli_error("momentarms: cannot write %s", path);
    printf("wrote %s\n", path);
    return 0;
}

/* The numeric options and the engine; exit code 2 on a bad one. */
static int read_numbers(const tlbf_cli_option *o, tlbf_ma_options *opt)
{
    const char *need[] = {"--coord", "--from", "--to", "--steps", "--out"};
    for (int k = 0; k < 5; ++k)
        if (!o[k].value) {
            tlbf_cli_error("momentarms: %s is required (see 'tlbf momentarms --help')", need[k]);
            return TLBF_EXIT_USAGE;
        }
    long steps = 0;
    opt->coordinate = o[0].value;
    if (tlbf_cli_double("--from", o[1].value, &opt->from_deg) ||
        tlbf_cli_double("--to", o[2].value, &opt->to_deg) ||
        tlbf_cli_int("--steps", o[3].value, &steps))
        return TLBF_EXIT_USAGE;
    if (steps < 1 || steps > 1000000) {
        tlbf_cli_error("momentarms: --steps %ld is not between 1 and 1000000", steps);
        return TLBF_EXIT_USAGE;
    }
    opt->steps = (int)steps;
    opt->muscles = o[5].value;
    const int engine = tlbf_path_engine_from_name(o[7].value ? o[7].value : "analytic");
    if (engine < 0) {
        tlbf_cli_error("momentarms: --paths '%s' is not an engine (analytic or simbody)",
                       o[7].value);
        return TLBF_EXIT_USAGE;
    }
    opt->engine = (tlbf_path_engine)engine;
    return 0;
}

/* --fit-wraps: the differences per muscle printed and put in each fitted
 * run's summary, and their plot. */
static int compare_fitted(const char *out_dir, int n_variants, const tlbf_ma_result *res,
                          json_t *runs, const tlbf_ma_options *opt, int no_plot)
{
    for (int k = 0; k < n_variants; ++k) {
        json_t *diff = tlbf_cli_fit_difference_json(&res[k], &res[n_variants + k]);
        for (size_t i = 0; i < json_array_size(diff); ++i) {
            const json_t *m = json_array_get(diff, i);
            printf("%s%s%s: moment arm with fitted wraps - with the model's: largest %+.3f mm "
                   "(at %.2f deg), rms %.3f mm\n",
                   json_string_value(json_object_get(m, "name")), res[k].variant[0] ? " " : "",
                   res[k].variant, 1000 * json_real_value(json_object_get(m, "max_difference")),
                   json_real_value(json_object_get(m, "at_deg")),
                   1000 * json_real_value(json_object_get(m, "rms_difference")));
        }
        json_object_set_new(json_array_get(runs, (size_t)(n_variants + k)),
                            "moment_arm_difference", diff);
    }
    if (no_plot) return TLBF_EXIT_OK;
    char base[4300];
    tlbf_error err = {0};
    snprintf(base, sizeof base, "%s/momentarms_fit_difference", out_dir);
    if (tlbf_cli_plot_fit_difference(base, &res[0], &res[n_variants], opt->muscles, &err))
        return tlbf_cli_report(&err);
    printf("figure: %s.svg, %s.png\n", base, base);
    return TLBF_EXIT_OK;
}

/* Split --variant's comma list (into buf); NULL alone when absent. */
static int split_variants(const char *list, char (*buf)[128], const char **variants)
{
    if (!list) {
        variants[0] = NULL;
        return 1;
    }
    int n = 0;
    for (const char *s = list; *s;) {
        size_t len = strcspn(s, ",");
        if (len == 0 || len >= 128 || n == MAX_VARIANTS) {
            tlbf_cli_error("momentarms: --variant '%s' is not a list of up to %d names", list,
                           MAX_VARIANTS);
            return -1;
        }
        snprintf(buf[n], 128, "%.*s", (int)len, s);
        variants[n] = buf[n];
        ++n;
        s += len;
        if (*s == ',') ++s;
    }
    return n;
}

int tlbf_cmd_momentarms(int argc, char **argv)
{
    const char *sets[MAX_SET];
    int n_sets = take_sets(&argc, argv, sets);
    if (n_sets < 0) return TLBF_EXIT_USAGE;
    tlbf_cli_option o[] = {{"--coord", 1, NULL},   {"--from", 1, NULL},  {"--to", 1, NULL},
                           {"--steps", 1, NULL},   {"--out", 1, NULL},   {"--muscles", 1, NULL},
                           {"--variant", 1, NULL}, {"--paths", 1, NULL}, {"--no-plot", 0, NULL},
                           {"--strict", 0, NULL},  {"--fit-wraps", 1, NULL}};
    const char *pos[1];
    int npos = 0, rc;
    if (tlbf_cli_begin(argc, argv, o, 11, pos, 1, 1, &npos, help,
                       "momentarms: expected one MODEL argument (see 'tlbf momentarms --help')",
                       &rc))
        return rc;
    tlbf_ma_options opt;
    memset(&opt, 0, sizeof opt);
    static char set_buf[MAX_SET][256], variant_buf[MAX_VARIANTS][128];
    const char *set_names[MAX_SET], *variants[MAX_VARIANTS];
    double set_values[MAX_SET];
    if ((rc = read_numbers(o, &opt)) ||
        (rc = parse_sets(n_sets, sets, set_buf, set_names, set_values)))
        return rc;
    opt.n_set = n_sets;
    opt.set_names = set_names;
    opt.set_values = set_values;
    const int n_variants = split_variants(o[6].value, variant_buf, variants);
    if (n_variants < 0) return TLBF_EXIT_USAGE;
    const char *out_dir = o[4].value;
    if (tlbf_cli_make_dirs(out_dir))
        return tlbf_cli_error("momentarms: cannot create output folder %s: %s", out_dir,
                              strerror(errno));
    tlbf_ma_result res[2 * MAX_VARIANTS];
    memset(res, 0, sizeof res);
    json_t *runs = json_array();
    int code = TLBF_EXIT_OK, done = 0;
    const char *fit = o[10].value;
    for (; done < n_variants && code == TLBF_EXIT_OK; ++done)
        code = run_variant(pos[0], variants[done], o[9].value != NULL, &opt, out_dir, &res[done],
                           runs, NULL);
    /* the same sweeps with the mesh-fitted wraps, after the model's own */
    for (int k = 0; fit && k < n_variants && code == TLBF_EXIT_OK; ++k, ++done)
        code = run_variant(pos[0], variants[k], o[9].value != NULL, &opt, out_dir,
                           &res[n_variants + k], runs, fit);
    if (code == TLBF_EXIT_OK && fit) code = compare_fitted(out_dir, n_variants, res, runs, &opt,
                                                           o[8].value != NULL);
    if (code == TLBF_EXIT_OK) code = write_summary(out_dir, pos[0], &opt, runs);
    if (code == TLBF_EXIT_OK && !o[8].value) {
        char base[4300], title[512];
        tlbf_error err = {0};
        snprintf(base, sizeof base, "%s/momentarms", out_dir);
        snprintf(title, sizeof title, "moment arms about %s", opt.coordinate);
        if (tlbf_ma_plot(base, title, done, res, opt.muscles, &err))
            code = tlbf_cli_report(&err);
        else
            printf("figure: %s.svg, %s.png\n", base, base);
    }
    for (int k = 0; k < done; ++k)
        tlbf_ma_result_free(&res[k]);
    json_decref(runs);
    return code;
}
