/* study_run.c - the units of a parameter study (tlbf_analysis.h, "parameter
 * studies"; docs/scaling.md): each draws its model, builds it and runs
 * static optimization over the motion, or sweeps a coordinate for the
 * muscles' moment arms; and the study's files, written from the units in
 * unit order so they do not depend on how the sweep ran. */
#define _POSIX_C_SOURCE 200809L
#include "sweep_internal.h"
#include "tlbf_analysis.h"

#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Per-muscle sums over the frames of one unit's run. */
typedef struct accumulator {
    int n;          /* columns: the muscles */
    double *sum_sq; /* activation^2 */
    double *peak_a, *peak_f;
    long frames;
} accumulator;

static int on_frame(void *user, const tlbf_so_frame *fr, tlbf_error *err)
{
    accumulator *acc = user;
    if (fr->n_columns < acc->n)
        return tlbf_error_set(err, TLBF_EINVAL, "static optimization gave %d columns, not %d",
                              fr->n_columns, acc->n);
    for (int k = 0; k < acc->n; ++k) {
        acc->sum_sq[k] += fr->activation[k] * fr->activation[k];
        acc->peak_a[k] = fmax(acc->peak_a[k], fr->activation[k]);
        acc->peak_f[k] = fmax(acc->peak_f[k], fr->force[k]);
    }
    ++acc->frames;
    return 0;
}

/* Static optimization on the unit's model; the results into v (3 per muscle,
 * then frames, unmet frames, worst residual). */
static int run_so(const tlbf_study *st, long unit, double *v, tlbf_error *err)
{
    int r = st->n_muscles;
    accumulator acc = {.n = r, .sum_sq = calloc((size_t)(3 * r), sizeof(double))};
    if (!acc.sum_sq) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (study unit)");
    acc.peak_a = acc.sum_sq + r;
    acc.peak_f = acc.sum_sq + 2 * r;
    for (int k = 0; k < r; ++k)
        acc.peak_a[k] = acc.peak_f[k] = -INFINITY;
    tlbf_model_desc d;
    tlbf_system *sys = NULL;
    tlbf_so_summary sum;
    int rc = tlbf_study_model(st, unit, &d, err);
    if (!rc) {
        rc = tlbf_system_build(&d, &sys, err);
        tlbf_model_desc_free(&d);
    }
    if (!rc) rc = tlbf_so_run(sys, &st->motion, &st->so, on_frame, &acc, &sum, NULL, err);
    if (!rc && acc.frames == 0)
        rc = tlbf_error_set(err, TLBF_EINVAL, "%s: no frame of the motion inside [%g, %g] s",
                            st->motion_path, st->so.t_from, st->so.t_to);
    for (int k = 0; !rc && k < r; ++k) {
        v[3 * k] = sqrt(acc.sum_sq[k] / (double)acc.frames);
        v[3 * k + 1] = acc.peak_a[k];
        v[3 * k + 2] = acc.peak_f[k];
    }
    if (!rc) {
        v[3 * r] = (double)sum.n_frames;
        v[3 * r + 1] = (double)sum.n_unmet;
        v[3 * r + 2] = sum.worst_residual;
    }
    if (sys) tlbf_system_free(sys);
    free(acc.sum_sq);
    return rc;
}

#define DEG (3.14159265358979323846 / 180.0)

/* Buffers of one moment-arm unit: q (n), lengths (r), arms (r x p). */
typedef struct ma_work {
    tlbf_muscle_set *set;
    tlbf_state *state;
    double *q, *length, *arms;
    int swept, col;
} ma_work;

/* Lengths and moment arms about the swept coordinate at angle_deg (the
 * other coordinates at their defaults); r = -dl/dq along the constraints. */
static int ma_at(const tlbf_study *st, ma_work *w, double angle_deg, tlbf_error *err)
{
    const tlbf_system *sys = tlbf_muscle_set_system(w->set);
    w->q[w->swept] = angle_deg * DEG;
    int rc = tlbf_state_set_q(sys, w->state, w->q, err);
    if (!rc) rc = tlbf_state_assemble(sys, w->state, err);
    if (!rc) rc = tlbf_muscle_moment_arms(w->set, w->state, w->length, w->arms, err);
    if (rc) tlbf_error_prefix(err, "%s = %.6g deg: ", st->ma.coordinate, angle_deg);
    return rc;
}

static int ma_sweep(const tlbf_study *st, ma_work *w, double *v, tlbf_error *err)
{
    const int r = st->n_muscles;
    double *lo = w->arms + r * tlbf_muscle_set_n_independent(w->set), *hi = lo + r;
    for (int m = 0; m < r; ++m) {
        v[3 * m] = 0;
        lo[m] = INFINITY;
        hi[m] = -INFINITY;
    }
    int rc = 0;
    for (int k = 0; !rc && k <= st->ma.steps; ++k) {
        double deg = st->ma.from_deg + (st->ma.to_deg - st->ma.from_deg) * k / st->ma.steps;
        rc = ma_at(st, w, deg, err);
        for (int m = 0; !rc && m < r; ++m) {
            v[3 * m] = fmax(v[3 * m], fabs(w->arms[m + r * w->col]));
            lo[m] = fmin(lo[m], w->length[m]);
            hi[m] = fmax(hi[m], w->length[m]);
        }
    }
    /* the middle by its own evaluation: with an odd step count no sample is there */
    if (!rc) rc = ma_at(st, w, 0.5 * (st->ma.from_deg + st->ma.to_deg), err);
    for (int m = 0; !rc && m < r; ++m) {
        v[3 * m + 1] = w->arms[m + r * w->col];
        v[3 * m + 2] = hi[m] - lo[m];
    }
    if (!rc) v[3 * r] = st->ma.steps + 1;
    return rc;
}

/* The coordinate sweep on the unit's model; the results into v (3 per
 * muscle, then the samples). */
static int run_ma(const tlbf_study *st, long unit, double *v, tlbf_error *err)
{
    tlbf_model_desc d;
    tlbf_system *sys = NULL;
    ma_work w = {.swept = -1, .col = -1};
    int rc = tlbf_study_model(st, unit, &d, err);
    if (!rc) {
        rc = tlbf_system_build(&d, &sys, err);
        tlbf_model_desc_free(&d);
    }
    if (!rc) rc = tlbf_muscle_set_create(sys, TLBF_PATHS_ANALYTIC, &w.set, err);
    if (!rc) rc = tlbf_state_create(sys, &w.state, err);
    if (!rc) {
        const int n = tlbf_system_n(sys), p = tlbf_muscle_set_n_independent(w.set);
        w.swept = tlbf_system_find_coordinate(sys, st->ma.coordinate);
        for (int k = 0; k < p; ++k)
            if (tlbf_muscle_set_independent(w.set, k) == w.swept) w.col = k;
        w.q = calloc((size_t)(n + st->n_muscles * (p + 3)), sizeof(double));
        if (!w.q) rc = tlbf_error_set(err, TLBF_ENOMEM, "out of memory (study unit)");
        else if (w.col < 0 || tlbf_muscle_set_count(w.set) != st->n_muscles)
            rc = tlbf_error_set(err, TLBF_EINVAL, "%s: '%s' is not an independent coordinate",
                                st->model_path, st->ma.coordinate);
        else {
            tlbf_state_get_q(sys, w.state, w.q);
            w.length = w.q + n;
            w.arms = w.length + st->n_muscles;
        }
    }
    if (!rc) rc = ma_sweep(st, &w, v, err);
    free(w.q);
    tlbf_state_free(w.state);
    tlbf_muscle_set_free(w.set);
    if (sys) tlbf_system_free(sys);
    return rc;
}

/* Units need no per-thread state: each builds its own model and system. */
static int worker_create(void *user, void **worker, tlbf_error *err)
{
    (void)user;
    *worker = malloc(1);
    return *worker ? 0 : tlbf_error_set(err, TLBF_ENOMEM, "out of memory (study worker)");
}

static void worker_free(void *user, void *worker)
{
    (void)user;
    free(worker);
}

static int run_unit(void *user, void *worker, long unit, tlbf_sweep_unit *out, tlbf_error *err)
{
    (void)worker;
    const tlbf_study *st = user;
    int V = tlbf_study_unit_values(st), nf = tlbf_study_draws(st);
    out->n = V;
    out->values = malloc((size_t)V * sizeof *out->values);
    if (!out->values) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (study unit)");
    for (int k = 0; k < V; ++k)
        out->values[k] = NAN; /* a failed unit keeps its factors, its results NaN */
    int rc = tlbf_study_draw(st, unit, out->values, err);
    if (!rc)
        rc = st->kind == TLBF_STUDY_MOMENT_ARMS ? run_ma(st, unit, out->values + nf, err)
                                               : run_so(st, unit, out->values + nf, err);
    if (rc) {
        char msg[sizeof err->message];
        snprintf(msg, sizeof msg, "%s", err->message);
        tlbf_error_set(err, rc, "unit %ld: %s", unit, msg);
    }
    return rc;
}

void tlbf_study_sweep_ops(const tlbf_study *st, tlbf_sweep_ops *ops)
{
    ops->user = (void *)st;
    ops->worker_create = worker_create;
    ops->worker_free = worker_free;
    ops->run = run_unit;
}

int tlbf_study_signature(const tlbf_study *st, char *buf, size_t size, tlbf_error *err)
{
    unsigned long long h = SWEEP_HASH_START;
    int rc = sweep_hash_file(st->source, &h, err);
    if (!rc) rc = sweep_hash_file(st->model_path, &h, err);
    if (!rc && st->motion_path) rc = sweep_hash_file(st->motion_path, &h, err);
    if (!rc)
        snprintf(buf, size, "study %s units %ld values %d fnv1a %016llx", st->name,
                 tlbf_study_units(st), tlbf_study_unit_values(st), h);
    return rc;
}

/* ------------------------------------------------------------ files */

static void put_number(FILE *f, double v)
{
    char num[40] = "";
    if (isfinite(v)) tlbf_format_double(v, num, sizeof num);
    fprintf(f, ",%s", num);
}

/* The three results per muscle, by kind. */
static const char *const *result_names(const tlbf_study *st)
{
    static const char *const so[3] = {"activation_rms", "activation_peak", "force_peak"};
    static const char *const ma[3] = {"moment_arm_peak_abs", "moment_arm_mid", "length_range"};
    return st->kind == TLBF_STUDY_MOMENT_ARMS ? ma : so;
}

static int write_csv(const tlbf_study *st, const tlbf_sweep_result *res, const char *path,
                     tlbf_error *err)
{
    FILE *f = fopen(path, "w");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot write: %s", path, strerror(errno));
    const char *const *results = result_names(st);
    const int ma = st->kind == TLBF_STUDY_MOMENT_ARMS;
    fprintf(f, "unit");
    for (int p = 0; p < st->n_params; ++p)
        for (int m = 0; m < st->n_drawn && st->params[p].which != TLBF_STUDY_PATH_POINT_OFFSET; ++m)
            fprintf(f, ",%s.%s_factor", st->desc.muscles[st->drawn[m]].name,
                    tlbf_study_parameter_name(st->params[p].which));
    for (int m = 0; st->n_offsets && m < st->n_drawn; ++m) {
        const tlbf_muscle_desc *mu = &st->desc.muscles[st->drawn[m]];
        for (int i = 0; i < mu->n_points; ++i)
            if (mu->points[i].type != TLBF_POINT_MOVING)
                fprintf(f, ",%s.%s.dx,%s.%s.dy,%s.%s.dz", mu->name, mu->points[i].name, mu->name,
                        mu->points[i].name, mu->name, mu->points[i].name);
    }
    for (int k = 0; k < st->n_muscles; ++k)
        for (int j = 0; j < 3; ++j)
            fprintf(f, ",%s.%s", st->muscle_names[k], results[j]);
    fprintf(f, ma ? ",samples,status\n" : ",frames,unmet_frames,worst_residual,status\n");
    int nf = tlbf_study_draws(st), r = st->n_muscles, V = tlbf_study_unit_values(st);
    for (long u = 0; u < res->n_units; ++u) {
        const tlbf_sweep_unit *un = &res->units[u];
        fprintf(f, "%ld", u);
        for (int k = 0; k < V; ++k)
            put_number(f, k < un->n ? un->values[k] : NAN);
        const char *status = un->code                                         ? "failed"
            : !ma && un->n > nf + 3 * r + 1 && un->values[nf + 3 * r + 1] > 0 ? "unmet"
                                                                       : "ok";
        fprintf(f, ",%s\n", status);
    }
    int bad = ferror(f);
    if (fclose(f) != 0 || bad)
        return tlbf_error_set(err, TLBF_EIO, "%s: cannot write: %s", path, strerror(errno));
    return 0;
}

/* mean, sd, min, max of column k over the units that ran */
static json_t *column_stats(const tlbf_sweep_result *res, int k)
{
    double sum = 0, sq = 0, lo = INFINITY, hi = -INFINITY;
    long n = 0;
    for (long u = 0; u < res->n_units; ++u) {
        const tlbf_sweep_unit *un = &res->units[u];
        if (un->code || k >= un->n) continue;
        sum += un->values[k];
        lo = fmin(lo, un->values[k]);
        hi = fmax(hi, un->values[k]);
        ++n;
    }
    double mean = n ? sum / (double)n : NAN;
    for (long u = 0; u < res->n_units; ++u) {
        const tlbf_sweep_unit *un = &res->units[u];
        if (!un->code && k < un->n) sq += (un->values[k] - mean) * (un->values[k] - mean);
    }
    json_t *o = json_object();
    json_object_set_new(o, "mean", n ? json_real(mean) : json_null());
    json_object_set_new(o, "sd", n > 1 ? json_real(sqrt(sq / (double)(n - 1))) : json_null());
    json_object_set_new(o, "min", n ? json_real(lo) : json_null());
    json_object_set_new(o, "max", n ? json_real(hi) : json_null());
    return o;
}

static int write_summary(const tlbf_study *st, const tlbf_sweep_result *res, const char *path,
                         tlbf_error *err)
{
    int nf = tlbf_study_draws(st), r = st->n_muscles, ma = st->kind == TLBF_STUDY_MOMENT_ARMS;
    const char *const *results = result_names(st);
    json_t *root = json_object(), *failed = json_array(), *muscles = json_array();
    json_object_set_new(root, "study", json_string(st->name));
    json_object_set_new(root, "model", json_string(st->model_path));
    if (ma) {
        json_t *sweep = json_object();
        json_object_set_new(sweep, "coordinate", json_string(st->ma.coordinate));
        json_object_set_new(sweep, "from_deg", json_real(st->ma.from_deg));
        json_object_set_new(sweep, "to_deg", json_real(st->ma.to_deg));
        json_object_set_new(sweep, "steps", json_integer(st->ma.steps));
        json_object_set_new(root, "momentarms", sweep);
    } else {
        json_object_set_new(root, "motion", json_string(st->motion_path));
    }
    json_object_set_new(root, "units", json_integer(res->n_units));
    json_object_set_new(root, "seed", json_integer((json_int_t)st->seed));
    long unmet = 0;
    for (long u = 0; u < res->n_units; ++u) {
        const tlbf_sweep_unit *un = &res->units[u];
        if (!un->code) {
            unmet += !ma && un->n > nf + 3 * r + 1 && un->values[nf + 3 * r + 1] > 0;
            continue;
        }
        json_t *fu = json_object();
        json_object_set_new(fu, "unit", json_integer(u));
        json_object_set_new(fu, "message", json_string(un->message ? un->message : ""));
        json_array_append_new(failed, fu);
    }
    if (!ma) json_object_set_new(root, "units_with_unmet_frames", json_integer(unmet));
    json_object_set_new(root, "failed", failed);
    for (int k = 0; k < r; ++k) {
        json_t *m = json_object();
        json_object_set_new(m, "name", json_string(st->muscle_names[k]));
        for (int j = 0; j < 3; ++j)
            json_object_set_new(m, results[j], column_stats(res, nf + 3 * k + j));
        json_array_append_new(muscles, m);
    }
    json_object_set_new(root, "muscles", muscles);
    int rc =
        json_dump_file(root, path, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(17))
        ? tlbf_error_set(err, TLBF_EIO, "%s: cannot write", path)
        : 0;
    json_decref(root);
    return rc;
}

int tlbf_study_write(const tlbf_study *st, const tlbf_sweep_result *res, const char *dir,
                     tlbf_error *err)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/study.csv", dir);
    int rc = write_csv(st, res, path, err);
    snprintf(path, sizeof path, "%s/summary.json", dir);
    if (!rc) rc = write_summary(st, res, path, err);
    return rc;
}
