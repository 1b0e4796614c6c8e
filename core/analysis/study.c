/* study.c - Monte Carlo studies of muscle parameters read from JSON
 * (tlbf_analysis.h, "parameter studies"; docs/scaling.md has the keys) and
 * the draws of their units. jansson parses; errors say "file:line: element:
 * cause", the line found by looking for the element's key in the text
 * (jansson keeps no lines). The units' runs and files are study_run.c's. */
#define _POSIX_C_SOURCE 200809L
#include "json_reader_internal.h"
#include "tlbf_analysis.h"

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <jansson.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const parameter_names[TLBF_STUDY_MAX_PARAMETERS] = {
    "max_isometric_force", "optimal_fiber_length", "tendon_slack_length", "path_point_offset"};

const char *tlbf_study_parameter_name(int which)
{
    return which >= 0 && which < TLBF_STUDY_MAX_PARAMETERS ? parameter_names[which] : "?";
}

typedef json_reader reader;

static int number(reader *r, json_t *v, const char *key, const char *what, double *out)
{
    return json_reader_number(r, v, key, what, 1e9, out);
}

/* A path in the study, relative to the study file's folder. */
static char *relative_path(const char *study, const char *path)
{
    const char *slash = strrchr(study, '/');
    if (path[0] == '/' || !slash) return tlbf_strdup(path);
    size_t n = (size_t)(slash - study) + 1 + strlen(path) + 1;
    char *out = malloc(n);
    if (out) snprintf(out, n, "%.*s%s", (int)(slash - study + 1), study, path);
    return out;
}

static int read_text(const char *path, char **text, tlbf_error *err)
{
    FILE *f = fopen(path, "rb");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot open the study", path);
    size_t cap = 4096, len = 0;
    char *buf = malloc(cap);
    size_t got;
    while (buf && (got = fread(buf + len, 1, cap - len - 1, f)) > 0) {
        len += got;
        if (len + 1 == cap) {
            char *bigger = realloc(buf, cap *= 2);
            if (!bigger) free(buf);
            buf = bigger;
        }
    }
    fclose(f);
    if (!buf) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (study)");
    buf[len] = 0;
    *text = buf;
    return 0;
}

/* path_point_offset: metres added to a coordinate of a point, so any sign;
 * a normal offset's mean defaults to 0 and its sd may be 0 (no change). */
static int read_offset(reader *r, json_t *v, const char *key, const char *what,
                       tlbf_study_parameter *p)
{
    const char *dist = json_string_value(json_object_get(v, "distribution"));
    json_t *lo = json_object_get(v, "min"), *hi = json_object_get(v, "max"),
           *mean = json_object_get(v, "mean");
    p->lo = -INFINITY;
    p->hi = INFINITY;
    p->a = 0;
    if (lo && number(r, lo, key, what, &p->lo)) return r->err->code;
    if (hi && number(r, hi, key, what, &p->hi)) return r->err->code;
    if (dist && !strcmp(dist, "uniform")) {
        p->distribution = TLBF_STUDY_UNIFORM;
        if (!lo || !hi || !(p->lo < p->hi))
            return json_reader_fail(r, key, "%s: a uniform offset needs \"min\" < \"max\" (metres)", what);
        p->a = p->lo;
        p->b = p->hi;
        return 0;
    }
    if (!dist || strcmp(dist, "normal"))
        return json_reader_fail(r, key, "%s: \"distribution\" must be \"uniform\" or \"normal\"", what);
    p->distribution = TLBF_STUDY_NORMAL;
    if ((mean && number(r, mean, key, what, &p->a)) ||
        number(r, json_object_get(v, "sd"), key, what, &p->b))
        return json_reader_fail(r, key, "%s: a normal offset needs \"sd\" (metres; \"mean\" 0 unless given)",
                    what);
    if (!(p->b >= 0)) return json_reader_fail(r, key, "%s: \"sd\" must be >= 0, not %g", what, p->b);
    double mass = p->b > 0 ? gsl_cdf_gaussian_P(p->hi - p->a, p->b) -
                                 gsl_cdf_gaussian_P(p->lo - p->a, p->b)
                           : (double)(p->a >= p->lo && p->a <= p->hi);
    if (!(mass > 1e-4))
        return json_reader_fail(r, key, "%s: [%g, %g] holds almost none of the normal (mean %g, sd %g)", what,
                    p->lo, p->hi, p->a, p->b);
    return 0;
}

/* One "parameters" entry: {"distribution": "uniform", "min", "max"} or
 * {"distribution": "normal", "mean", "sd", optional "min", "max"}. The
 * factors scale the model's values, so they must stay positive. */
static int read_parameter(reader *r, json_t *v, const char *key, tlbf_study_parameter *p)
{
    static const char *const keys[] = {"distribution", "min", "max", "mean", "sd", NULL};
    char what[160];
    snprintf(what, sizeof what, "parameters: %s", key);
    if (!json_is_object(v)) return json_reader_fail(r, key, "%s: expected an object", what);
    if (json_reader_check_keys(r, v, what, keys)) return r->err->code;
    if (p->which == TLBF_STUDY_PATH_POINT_OFFSET) return read_offset(r, v, key, what, p);
    const char *dist = json_string_value(json_object_get(v, "distribution"));
    json_t *lo = json_object_get(v, "min"), *hi = json_object_get(v, "max");
    p->lo = 0;
    p->hi = INFINITY;
    if (lo && number(r, lo, key, what, &p->lo)) return r->err->code;
    if (hi && number(r, hi, key, what, &p->hi)) return r->err->code;
    if (dist && !strcmp(dist, "uniform")) {
        p->distribution = TLBF_STUDY_UNIFORM;
        if (!lo || !hi) return json_reader_fail(r, key, "%s: a uniform factor needs \"min\" and \"max\"", what);
        p->a = p->lo;
        p->b = p->hi;
    } else if (dist && !strcmp(dist, "normal")) {
        p->distribution = TLBF_STUDY_NORMAL;
        if (number(r, json_object_get(v, "mean"), key, what, &p->a) ||
            number(r, json_object_get(v, "sd"), key, what, &p->b))
            return json_reader_fail(r, key, "%s: a normal factor needs \"mean\" and \"sd\" (numbers)", what);
        if (!(p->b > 0)) return json_reader_fail(r, key, "%s: \"sd\" must be positive, not %g", what, p->b);
        /* the truncation keeps at least a 1e-4 chance per draw */
        double mass =
            gsl_cdf_gaussian_P(p->hi - p->a, p->b) - gsl_cdf_gaussian_P(p->lo - p->a, p->b);
        if (!(mass > 1e-4))
            return json_reader_fail(r, key, "%s: [%g, %g] holds almost none of the normal (mean %g, sd %g)",
                        what, p->lo, p->hi, p->a, p->b);
    } else {
        return json_reader_fail(r, key, "%s: \"distribution\" must be \"uniform\" or \"normal\"", what);
    }
    if (!(p->lo > 0) || !(p->lo < p->hi))
        return json_reader_fail(r, key,
                    "%s: the factors must lie in an interval of positive numbers, not [%g, %g] "
                    "(give \"min\" > 0)",
                    what, p->lo, p->hi);
    return 0;
}

static int read_parameters(reader *r, json_t *root, tlbf_study *st)
{
    json_t *ps = json_object_get(root, "parameters");
    if (!json_is_object(ps) || json_object_size(ps) == 0)
        return json_reader_fail(r, "parameters",
                    "parameters: expected an object naming at least one of "
                    "max_isometric_force, optimal_fiber_length, "
                    "tendon_slack_length, path_point_offset");
    if (json_reader_check_keys(r, ps, "parameters",
                   (const char *const[]){parameter_names[0], parameter_names[1], parameter_names[2],
                                         parameter_names[3], NULL}))
        return r->err->code;
    /* the fixed order of the names, whatever the file's order: the draws
     * must not depend on how jansson iterates */
    for (int k = 0; k < TLBF_STUDY_MAX_PARAMETERS; ++k) {
        json_t *v = json_object_get(ps, parameter_names[k]);
        if (!v) continue;
        tlbf_study_parameter *p = &st->params[st->n_params];
        p->which = k;
        if (read_parameter(r, v, parameter_names[k], p)) return r->err->code;
        ++st->n_params;
        if (k != TLBF_STUDY_PATH_POINT_OFFSET) {
            st->n_factors += st->n_drawn;
            continue;
        }
        for (int m = 0; m < st->n_drawn; ++m) {
            const tlbf_muscle_desc *mu = &st->desc.muscles[st->drawn[m]];
            for (int i = 0; i < mu->n_points; ++i)
                st->n_offsets += mu->points[i].type == TLBF_POINT_MOVING ? 0 : 3;
        }
    }
    return 0;
}

/* "muscles": names of the muscles whose parameters are drawn (all when absent). */
static int read_muscles(reader *r, json_t *root, tlbf_study *st)
{
    json_t *list = json_object_get(root, "muscles");
    int n = list ? (int)json_array_size(list) : st->desc.n_muscles;
    if (list && (!json_is_array(list) || n == 0))
        return json_reader_fail(r, "muscles", "muscles: expected a list of the model's muscle names");
    if (n == 0) return json_reader_fail(r, "model", "model %s has no muscles to draw", st->model_path);
    st->drawn = calloc((size_t)n, sizeof *st->drawn);
    if (!st->drawn) return tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory (study)");
    for (int i = 0; i < n; ++i) {
        if (!list) {
            st->drawn[st->n_drawn++] = i;
            continue;
        }
        const char *name = json_string_value(json_array_get(list, (size_t)i));
        int m = name ? tlbf_model_find_muscle(&st->desc, name) : -1;
        if (m < 0)
            return json_reader_fail(r, "muscles", "muscles: \"%s\" is not a muscle of %s",
                        name ? name : "(not a string)", st->model_path);
        for (int j = 0; j < st->n_drawn; ++j)
            if (st->drawn[j] == m) return json_reader_fail(r, "muscles", "muscles: \"%s\" twice", name);
        st->drawn[st->n_drawn++] = m;
    }
    return 0;
}

static int read_so(reader *r, json_t *root, tlbf_study *st)
{
    static const char *const keys[] = {"lowpass_hz", "physiology",    "solver", "from",
                                       "to",         "count_passive", NULL};
    tlbf_so_options_default(&st->so);
    json_t *so = json_object_get(root, "static_optimization"), *v;
    if (!so) return 0;
    const char *what = "static_optimization";
    if (!json_is_object(so)) return json_reader_fail(r, what, "%s: expected an object", what);
    if (json_reader_check_keys(r, so, what, keys)) return r->err->code;
    if ((v = json_object_get(so, "lowpass_hz")) &&
        (number(r, v, "lowpass_hz", what, &st->so.lowpass_hz) || !(st->so.lowpass_hz > 0)))
        return json_reader_fail(r, "lowpass_hz", "%s: \"lowpass_hz\" must be a positive frequency", what);
    if ((v = json_object_get(so, "from")) && number(r, v, "from", what, &st->so.t_from))
        return r->err->code;
    if ((v = json_object_get(so, "to")) && number(r, v, "to", what, &st->so.t_to))
        return r->err->code;
    if ((v = json_object_get(so, "physiology"))) {
        if (!json_is_boolean(v))
            return json_reader_fail(r, "physiology", "%s: physiology: true or false", what);
        st->so.physiology = json_is_true(v);
    }
    if ((v = json_object_get(so, "count_passive"))) {
        if (!json_is_boolean(v))
            return json_reader_fail(r, "count_passive", "%s: count_passive: true or false", what);
        st->so.count_passive = json_is_true(v);
    }
    if ((v = json_object_get(so, "solver"))) {
        tlbf_error e = {0};
        if (!json_is_string(v) ||
            tlbf_qp_solver_from_name(json_string_value(v), &st->so.solver, &e))
            return json_reader_fail(r, "solver", "%s: solver: %s", what,
                        e.message[0] ? e.message : "expected a solver name");
    }
    return 0;
}

/* "momentarms": {"coordinate", "from_deg", "to_deg", "steps"}; the
 * coordinate is checked against the model in check_momentarms. */
static int read_momentarms(reader *r, json_t *ma, tlbf_study *st)
{
    static const char *const keys[] = {"coordinate", "from_deg", "to_deg", "steps", NULL};
    const char *what = "momentarms";
    if (!json_is_object(ma)) return json_reader_fail(r, what, "%s: expected an object", what);
    if (json_reader_check_keys(r, ma, what, keys)) return r->err->code;
    const char *name = json_string_value(json_object_get(ma, "coordinate"));
    if (!name) return json_reader_fail(r, what, "%s: \"coordinate\": expected the swept coordinate's name", what);
    if (number(r, json_object_get(ma, "from_deg"), "from_deg", "momentarms: from_deg",
               &st->ma.from_deg) ||
        number(r, json_object_get(ma, "to_deg"), "to_deg", "momentarms: to_deg", &st->ma.to_deg))
        return r->err->code;
    if (!(st->ma.from_deg < st->ma.to_deg))
        return json_reader_fail(r, "to_deg", "%s: \"to_deg\" %g must be above \"from_deg\" %g", what,
                    st->ma.to_deg, st->ma.from_deg);
    json_t *steps = json_object_get(ma, "steps");
    if (!json_is_integer(steps) || json_integer_value(steps) < 1 ||
        json_integer_value(steps) > 1000000)
        return json_reader_fail(r, "steps", "%s: \"steps\": expected a whole number from 1 to 10^6", what);
    st->ma.steps = (int)json_integer_value(steps);
    st->ma.coordinate = tlbf_strdup(name);
    return st->ma.coordinate ? 0 : tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory (study)");
}

/* "momentarms" makes a moment-arm study; without it the study is one of
 * static optimization (its options optional); never both. */
static int read_kind(reader *r, json_t *root, tlbf_study *st)
{
    json_t *so = json_object_get(root, "static_optimization"),
           *ma = json_object_get(root, "momentarms");
    if (so && ma)
        return json_reader_fail(r, "momentarms",
                    "\"momentarms\": a study is either \"static_optimization\" or "
                    "\"momentarms\", not both");
    st->kind = ma ? TLBF_STUDY_MOMENT_ARMS : TLBF_STUDY_STATIC_OPTIMIZATION;
    return ma ? read_momentarms(r, ma, st) : 0;
}

static int read_strings(reader *r, json_t *root, tlbf_study *st)
{
    static const char *const keys[] = {
        "study",   "description", "model",   "variant",    "motion",
        "samples", "seed",        "muscles", "parameters", "static_optimization",
        "momentarms", NULL};
    if (json_reader_check_keys(r, root, "study", keys)) return r->err->code;
    const char *name = json_string_value(json_object_get(root, "study"));
    const char *model = json_string_value(json_object_get(root, "model"));
    const char *motion = json_string_value(json_object_get(root, "motion"));
    const char *desc = json_string_value(json_object_get(root, "description"));
    const char *variant = json_string_value(json_object_get(root, "variant"));
    if (!name || !name[0] || strpbrk(name, "\t\n"))
        return json_reader_fail(r, "study", "\"study\": expected the study's name (one line)");
    if (!model) return json_reader_fail(r, "model", "\"model\": expected the model file (.osim or .json)");
    if (st->kind == TLBF_STUDY_STATIC_OPTIMIZATION && !motion)
        return json_reader_fail(r, "motion", "\"motion\": expected the motion file (.mot or .sto)");
    if (st->kind == TLBF_STUDY_MOMENT_ARMS && motion)
        return json_reader_fail(r, "motion", "\"motion\": a moment-arm study sweeps a coordinate, it takes no "
                                 "motion");
    st->name = tlbf_strdup(name);
    st->description = tlbf_strdup(desc ? desc : "");
    st->variant = variant ? tlbf_strdup(variant) : NULL;
    st->model_path = relative_path(r->src, model);
    st->motion_path = motion ? relative_path(r->src, motion) : NULL;
    json_t *n = json_object_get(root, "samples"), *seed = json_object_get(root, "seed");
    if (!json_is_integer(n) || json_integer_value(n) < 1 || json_integer_value(n) > 100000000)
        return json_reader_fail(r, "samples", "\"samples\": expected a whole number from 1 to 10^8");
    if (!json_is_integer(seed) || json_integer_value(seed) < 0)
        return json_reader_fail(r, "seed", "\"seed\": expected a whole number >= 0");
    st->samples = (long)json_integer_value(n);
    st->seed = (unsigned long)json_integer_value(seed);
    return 0;
}

/* The swept coordinate: an unlocked, independent, rotational coordinate of
 * the base model, one the muscles' moment arms are taken about. */
static int check_momentarms(reader *r, tlbf_study *st, const tlbf_system *sys)
{
    const char *name = st->ma.coordinate;
    int c = tlbf_model_find_coordinate(&st->desc, name);
    if (c < 0)
        return json_reader_fail(r, "coordinate", "momentarms: model %s has no coordinate \"%s\"",
                    st->model_path, name);
    int si = tlbf_system_coordinate_of_desc(sys, c);
    if (st->desc.coords[c].locked || si < 0 || tlbf_system_coordinate_is_dependent(sys, si))
        return json_reader_fail(r, "coordinate",
                    "momentarms: coordinate \"%s\" of %s is locked or follows a coupling: give "
                    "an independent one",
                    name, st->model_path);
    if (st->desc.coords[c].motion == TLBF_MOTION_TRANSLATIONAL)
        return json_reader_fail(r, "coordinate",
                    "momentarms: coordinate \"%s\" is translational; from_deg/to_deg are "
                    "degrees of a rotational coordinate",
                    name);
    st->muscle_names = calloc((size_t)st->desc.n_muscles + 1, sizeof *st->muscle_names);
    if (!st->muscle_names) return tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
    for (int m = 0; m < st->desc.n_muscles; ++m)
        st->muscle_names[st->n_muscles++] = tlbf_strdup(st->desc.muscles[m].name);
    return 0;
}

/* The base model built once: it compiles, and static optimization's muscle
 * columns give the per-muscle results their names. */
static int check_model(reader *r, tlbf_study *st)
{
    tlbf_system *sys = NULL;
    int rc = tlbf_system_build(&st->desc, &sys, r->err);
    if (rc) return rc;
    if (st->kind == TLBF_STUDY_MOMENT_ARMS) {
        rc = check_momentarms(r, st, sys);
        tlbf_system_free(sys);
        return rc;
    }
    const char **labels = calloc((size_t)st->desc.n_muscles + 1, sizeof *labels);
    int n = labels ? tlbf_so_labels(sys, &st->so, labels) : 0;
    st->muscle_names = calloc((size_t)n + 1, sizeof *st->muscle_names);
    if (!labels || !st->muscle_names) rc = tlbf_error_set(r->err, TLBF_ENOMEM, "out of memory");
    for (int i = 0; !rc && i < n; ++i)
        st->muscle_names[st->n_muscles++] = tlbf_strdup(labels[i]);
    if (!rc && n == 0)
        rc = tlbf_error_set(r->err, TLBF_EINVAL, "%s: no muscle static optimization can use",
                            st->model_path);
    free(labels);
    tlbf_system_free(sys);
    return rc;
}

int tlbf_study_read(const char *path, tlbf_study *st, tlbf_notes *notes, tlbf_error *err)
{
    memset(st, 0, sizeof *st);
    st->source = tlbf_strdup(path);
    reader r = {.src = path, .err = err};
    int rc = read_text(path, &r.text, err);
    json_error_t je;
    json_t *root = NULL;
    if (!rc && !(root = json_loads(r.text, 0, &je)))
        rc = tlbf_error_set(err, TLBF_EPARSE, "%s:%d: %s", path, je.line, je.text);
    if (!rc && !json_is_object(root)) rc = json_reader_fail(&r, NULL, "expected a JSON object");
    if (!rc) rc = read_kind(&r, root, st);
    if (!rc) rc = read_strings(&r, root, st);
    if (!rc) rc = tlbf_model_read(st->model_path, st->variant, NULL, &st->desc, notes, err);
    if (!rc) rc = read_muscles(&r, root, st);
    if (!rc) rc = read_parameters(&r, root, st);
    if (!rc) rc = read_so(&r, root, st);
    if (!rc && st->motion_path) rc = tlbf_table_read(st->motion_path, &st->motion, err);
    if (!rc) rc = check_model(&r, st);
    st->so.source = st->motion_path;
    json_decref(root);
    free(r.text);
    if (rc) tlbf_study_free(st);
    return rc;
}

void tlbf_study_free(tlbf_study *st)
{
    if (!st) return;
    free(st->source);
    free(st->name);
    free(st->description);
    free(st->model_path);
    free(st->motion_path);
    free(st->variant);
    free(st->ma.coordinate);
    tlbf_model_desc_free(&st->desc);
    tlbf_table_free(&st->motion);
    free(st->drawn);
    for (int i = 0; st->muscle_names && i < st->n_muscles; ++i)
        free(st->muscle_names[i]);
    free(st->muscle_names);
    memset(st, 0, sizeof *st);
}

long tlbf_study_units(const tlbf_study *st)
{
    return st->samples;
}

int tlbf_study_draws(const tlbf_study *st)
{
    return st->n_factors + st->n_offsets;
}

int tlbf_study_unit_values(const tlbf_study *st)
{
    return tlbf_study_draws(st) + 3 * st->n_muscles +
        (st->kind == TLBF_STUDY_MOMENT_ARMS ? 1 : 3);
}

/* SplitMix64 (Steele, Lea & Flood 2014), hand-written: GSL has no hash of
 * two integers to a seed. Mixing (seed, unit) this way gives every unit
 * its own MT19937 stream, whatever order the units run in. */
static unsigned long unit_seed(unsigned long seed, long unit)
{
    uint64_t z = (uint64_t)seed * 0x9E3779B97F4A7C15ULL + (uint64_t)unit + 1;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return (unsigned long)(z & 0xffffffffUL) | 1UL; /* MT19937 takes 32 bits; 0 is its default */
}

/* One draw of a parameter; the normal truncated by rejection (the read
 * checked the interval keeps >= 1e-4 of it). */
static int draw_one(const tlbf_study_parameter *par, gsl_rng *g, long unit, double *x,
                    tlbf_error *err)
{
    if (par->distribution == TLBF_STUDY_UNIFORM) {
        *x = par->a + (par->b - par->a) * gsl_rng_uniform(g);
        return 0;
    }
    for (int tries = 0; tries < 1000000; ++tries) {
        *x = par->a + (par->b > 0 ? gsl_ran_gaussian(g, par->b) : 0.0);
        if (*x >= par->lo && *x <= par->hi) return 0;
    }
    return tlbf_error_set(err, TLBF_ENUMERIC, "unit %ld: no %s drawn inside [%g, %g]", unit,
                          parameter_names[par->which], par->lo, par->hi);
}

int tlbf_study_draw(const tlbf_study *st, long unit, double *draws, tlbf_error *err)
{
    gsl_rng *g = gsl_rng_alloc(gsl_rng_mt19937);
    if (!g) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (random numbers)");
    gsl_rng_set(g, unit_seed(st->seed, unit));
    int rc = 0, k = 0;
    for (int p = 0; p < st->n_params && !rc; ++p) {
        const tlbf_study_parameter *par = &st->params[p];
        if (par->which != TLBF_STUDY_PATH_POINT_OFFSET) {
            for (int m = 0; m < st->n_drawn && !rc; ++m)
                rc = draw_one(par, g, unit, &draws[k++], err);
            continue;
        }
        /* drawn muscle, point, axis: the order study.csv's columns name */
        for (int j = 0; j < st->n_offsets && !rc; ++j)
            rc = draw_one(par, g, unit, &draws[k++], err);
    }
    gsl_rng_free(g);
    return rc;
}

int tlbf_study_model(const tlbf_study *st, long unit, tlbf_model_desc *out, tlbf_error *err)
{
    int n = tlbf_study_draws(st);
    double *f = malloc((size_t)(n > 0 ? n : 1) * sizeof *f);
    if (!f) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (study)");
    int rc = tlbf_study_draw(st, unit, f, err);
    if (!rc) rc = tlbf_model_desc_copy(out, &st->desc, err);
    for (int p = 0; !rc && p < st->n_params; ++p) {
        if (st->params[p].which == TLBF_STUDY_PATH_POINT_OFFSET) continue;
        for (int m = 0; m < st->n_drawn; ++m) {
            tlbf_muscle_desc *mu = &out->muscles[st->drawn[m]];
            double x = f[p * st->n_drawn + m];
            if (st->params[p].which == 0) mu->max_isometric_force *= x;
            if (st->params[p].which == 1) mu->optimal_fiber_length *= x;
            if (st->params[p].which == 2) mu->tendon_slack_length *= x;
        }
    }
    const double *offset = f + st->n_factors;
    for (int m = 0; !rc && st->n_offsets && m < st->n_drawn; ++m) {
        tlbf_muscle_desc *mu = &out->muscles[st->drawn[m]];
        for (int i = 0; i < mu->n_points; ++i) {
            if (mu->points[i].type == TLBF_POINT_MOVING) continue;
            for (int a = 0; a < 3; ++a)
                mu->points[i].location[a] += *offset++;
        }
    }
    free(f);
    return rc;
}
