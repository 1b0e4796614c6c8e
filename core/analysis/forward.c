/* forward.c - forward simulation with muscles (docs/forward.md): activation
 * and fibre-length states integrated with the multibody state by one
 * integrator, OpenSim's ForwardTool semantics for the initial state, the
 * controls and the results' layout. */
#define _POSIX_C_SOURCE 200809L /* mkdir */
#include "forward_internal.h"
#include "tlbf_analysis.h"
#include "tlbf_muscle.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static const double DEGREE = 0.017453292519943295; /* pi / 180 */

void tlbf_forward_options_default(tlbf_forward_options *o)
{
    memset(o, 0, sizeof *o);
    o->t_start = NAN;
    o->t_end = NAN;
    o->accuracy = 1e-5;
    o->equilibrate = 1;
    o->dynamics = TLBF_MUSCLE_DYNAMICS_AUTO;
}

/* AUTO follows the model file (fwd_opensim2_is_default), with a note. */
static tlbf_muscle_dynamics resolve_dynamics(const tlbf_model_desc *d, tlbf_muscle_dynamics asked,
                                             tlbf_notes *notes)
{
    if (asked != TLBF_MUSCLE_DYNAMICS_AUTO) return asked;
    char why[300];
    const int legacy = fwd_opensim2_is_default(d, why, sizeof why);
    if (notes)
        tlbf_notes_add(notes, "%s: %s: the muscles follow %s; --muscle-dynamics %s gives %s",
                       d->source && d->source[0] ? d->source : d->name, why,
                       legacy ? "OpenSim 2's Thelen2003Muscle" : "the muscle model (OpenSim 4's)",
                       legacy ? "model" : "opensim2",
                       legacy ? "the muscle model's" : "OpenSim 2's Thelen2003Muscle");
    return legacy ? TLBF_MUSCLE_DYNAMICS_OPENSIM2 : TLBF_MUSCLE_DYNAMICS_MODEL;
}

/* Everything one dynamics evaluation needs, sized before the run. */
typedef struct fwd {
    const tlbf_system *sys;
    const tlbf_controls *controls;
    tlbf_muscle_set *set;
    tlbf_muscle_dynamics dynamics;
    int n, r;
    int *control_of;            /* r: control index or -1 */
    fwd_thelen2 *thelen2;       /* r: OpenSim 2's muscles (TLBF_MUSCLE_DYNAMICS_OPENSIM2) */
    double *length, *L, *ldot;  /* r, r x n, r */
    double *force, *excitation; /* r */
    tlbf_error err;             /* why the last evaluation failed */
} fwd;

static void fwd_free(fwd *f)
{
    free(f->control_of);
    free(f->thelen2);
    free(f->length);
    free(f->L);
    free(f->ldot);
    free(f->force);
    free(f->excitation);
    tlbf_muscle_set_free(f->set);
}

static double clamp01(double a)
{
    return a < 0.0 ? 0.0 : (a > 1.0 ? 1.0 : a);
}

static int fwd_init(fwd *f, const tlbf_system *sys, const tlbf_controls *c,
                    const tlbf_forward_options *o, tlbf_notes *notes, tlbf_error *err)
{
    memset(f, 0, sizeof *f);
    f->sys = sys;
    f->controls = c;
    f->n = tlbf_system_n(sys);
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    f->dynamics = resolve_dynamics(d, o->dynamics, notes);
    int rc = tlbf_muscle_set_create(sys, TLBF_PATHS_ANALYTIC, &f->set, err);
    if (rc) return rc;
    const int r = f->r = tlbf_muscle_set_count(f->set), n = f->n;
    if (r == 0)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: model '%s' has no muscles: nothing for the controls to drive",
                              d->source && d->source[0] ? d->source : d->name, d->name);
    size_t rr = (size_t)r;
    f->control_of = calloc(rr, sizeof *f->control_of);
    f->thelen2 = calloc(rr, sizeof *f->thelen2);
    f->length = calloc(rr, sizeof(double));
    f->L = calloc(rr * (size_t)n, sizeof(double));
    f->ldot = calloc(rr, sizeof(double));
    f->force = calloc(rr, sizeof(double));
    f->excitation = calloc(rr, sizeof(double));
    if (!f->control_of || !f->thelen2 || !f->length || !f->L || !f->ldot || !f->force ||
        !f->excitation)
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    for (int i = 0; i < r; ++i) {
        const tlbf_muscle_desc *m = tlbf_muscle_set_desc(f->set, i);
        if (strcmp(m->class_name, "PathActuator") == 0)
            return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                                  "%s: '%s' is a PathActuator, which has no activation or fibre "
                                  "state: tlbf forward drives muscles only",
                                  d->source && d->source[0] ? d->source : d->name, m->name);
        const char *src = d->source && d->source[0] ? d->source : d->name;
        if (f->dynamics == TLBF_MUSCLE_DYNAMICS_OPENSIM2 &&
            (rc = fwd_thelen2_init(m, src, &f->thelen2[i], err)))
            return rc;
        f->control_of[i] = tlbf_controls_find(c, m->name);
        if (f->control_of[i] < 0 && notes)
            tlbf_notes_add(notes, "%s: no control for muscle '%s': its excitation is 0", c->source,
                           m->name);
    }
    for (int k = 0; k < c->n; ++k)
        if (tlbf_muscle_set_find(f->set, c->names[k]) < 0) {
            char list[512] = "";
            for (int i = 0; i < r && strlen(list) < sizeof list - 80; ++i)
                snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", i ? ", " : "",
                         tlbf_muscle_set_desc(f->set, i)->name);
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "%s: control '%s' names no muscle of model '%s' (its muscles: "
                                  "%s)",
                                  c->source, c->names[k], d->name, list);
        }
    return 0;
}

/* Muscle i's tendon force and its rates at (lmt, vmt) for activation a,
 * fibre length lf and excitation u. */
static int muscle_rates(const fwd *f, int i, double lmt, double vmt, double u, double a, double lf,
                        double *force, double *adot, double *lfdot, tlbf_error *err)
{
    if (f->dynamics == TLBF_MUSCLE_DYNAMICS_OPENSIM2) {
        fwd_thelen2_state(&f->thelen2[i], lmt, vmt, a, lf, force, lfdot);
        *adot = fwd_thelen2_activation_rate(&f->thelen2[i], u, a);
        return 0;
    }
    const struct tlbf_muscle *m = tlbf_muscle_set_muscle(f->set, i);
    tlbf_muscle_eval e;
    int rc = tlbf_muscle_eval_state(m, lmt, vmt, clamp01(a), lf, &e, err);
    if (rc) return rc;
    *force = e.force;
    *lfdot = e.fiber_velocity;
    *adot = tlbf_muscle_activation_rate(m, u, a);
    return 0;
}

/* Tendon forces at st for the states z (activations, then fibre lengths),
 * their generalized force tau (n, may be NULL) and the rates zdot (2r, may
 * be NULL). No allocation. */
static int fwd_eval(fwd *f, tlbf_state *st, const double *z, double *tau, double *zdot,
                    tlbf_error *err)
{
    const int r = f->r, n = f->n;
    int rc = tlbf_muscle_paths(f->set, st, f->length, f->L, f->ldot, err);
    if (rc) return rc;
    const double t = tlbf_state_get_time(f->sys, st);
    for (int i = 0; i < r; ++i) {
        const int k = f->control_of[i];
        f->excitation[i] = k >= 0 ? tlbf_controls_value(f->controls, k, t) : 0.0;
        double adot, lfdot;
        rc = muscle_rates(f, i, f->length[i], f->ldot[i], f->excitation[i], z[i], z[r + i],
                          &f->force[i], &adot, &lfdot, err);
        if (rc) return rc;
        if (zdot) {
            zdot[i] = adot;
            zdot[r + i] = lfdot;
        }
    }
    for (int j = 0; tau && j < n; ++j) {
        double s = 0.0;
        for (int i = 0; i < r; ++i)
            s += f->L[i + (size_t)r * j] * f->force[i];
        tau[j] = -s;
    }
    return 0;
}

static int fwd_callback(void *user, const tlbf_system *sys, tlbf_state *view, const double *z,
                        double *tau, double *zdot)
{
    (void)sys;
    fwd *f = user;
    return fwd_eval(f, view, z, tau, zdot, &f->err);
}

/* ------------------------------------------------------ initial state */

/* What a states column is: 0 q, 1 u, 2 activation, 3 fibre length, with
 * its index (system coordinate or muscle); -1 when it is no state of the
 * model, -2 for a locked coordinate (ignored). OpenSim 4's paths
 * (/jointset/J/C/value, /forceset/M/activation) and the older names
 * (C, C_u, M.activation, M.fiber_length) are both understood. */
static int classify(const fwd *f, const char *label, int *index)
{
    char name[256];
    const char *kinds[] = {"/value", "/speed", "/activation", "/fiber_length"};
    if (label[0] == '/') {
        const char *last = strrchr(label, '/'), *prev = last;
        while (prev > label && prev[-1] != '/')
            --prev;
        if (prev <= label) return -1;
        snprintf(name, sizeof name, "%.*s", (int)(last - prev), prev);
        for (int kind = 0; kind < 4; ++kind)
            if (strcmp(last, kinds[kind]) == 0) {
                *index = kind < 2 ? tlbf_system_find_coordinate(f->sys, name)
                                  : tlbf_muscle_set_find(f->set, name);
                return *index >= 0 ? kind : -1;
            }
        return -1;
    }
    if ((*index = tlbf_system_find_coordinate(f->sys, label)) >= 0) return 0;
    const tlbf_model_desc *d = tlbf_system_desc(f->sys);
    for (int k = 0; k < d->n_coords; ++k)
        if (strcmp(d->coords[k].name, label) == 0) return -2;
    snprintf(name, sizeof name, "%s", label);
    size_t len = strlen(name);
    if (len > 2 && strcmp(name + len - 2, "_u") == 0) {
        name[len - 2] = '\0';
        if ((*index = tlbf_system_find_coordinate(f->sys, name)) >= 0) return 1;
        for (int k = 0; k < d->n_coords; ++k)
            if (strcmp(d->coords[k].name, name) == 0) return -2;
        name[len - 2] = '_';
    }
    const char *suffix[] = {".activation", ".fiber_length"};
    for (int kind = 0; kind < 2; ++kind) {
        size_t k = strlen(suffix[kind]);
        if (len > k && strcmp(name + len - k, suffix[kind]) == 0) {
            name[len - k] = '\0';
            *index = tlbf_muscle_set_find(f->set, name);
            return *index >= 0 ? 2 + kind : -1;
        }
    }
    return -1;
}

static int is_angle(const tlbf_system *sys, int i)
{
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    return d->coords[tlbf_system_coordinate_desc(sys, i)].motion != TLBF_MOTION_TRANSLATIONAL;
}

/* The row of `initial` at or before t0 (OpenSim: "the closest earlier set of
 * states"), into st (q, u, t) and z (activations, fibre lengths; NaN where
 * the file has none). */
static int initial_state(fwd *f, const tlbf_table *initial, const char *src, double t0,
                         tlbf_state *st, double *z, tlbf_notes *notes, tlbf_error *err)
{
    const int r = f->r, n = f->n;
    int row = -1;
    for (int k = 0; k < initial->n_rows; ++k)
        if (initial->time[k] <= t0 + 1e-12) row = k;
    if (row < 0)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: no initial state at or before t = %g s (the file starts at %g "
                              "s)",
                              src, t0, initial->n_rows ? initial->time[0] : NAN);
    char bad[512] = "";
    int n_bad = 0, seen[4] = {0, 0, 0, 0};
    double *q = calloc((size_t)n, sizeof *q), *u = calloc((size_t)n, sizeof *u);
    if (!q || !u) {
        free(q);
        free(u);
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    }
    tlbf_state_get_q(f->sys, st, q);
    tlbf_state_get_u(f->sys, st, u);
    for (int i = 0; i < 2 * r; ++i)
        z[i] = NAN;
    const double *v = initial->data + (size_t)row * initial->n_cols;
    for (int c = 0; c < initial->n_cols; ++c) {
        int idx = -1, kind = classify(f, initial->labels[c], &idx);
        if (kind == -1) {
            if (n_bad++ < 4)
                snprintf(bad + strlen(bad), sizeof bad - strlen(bad), "%s'%s'",
                         n_bad > 1 ? ", " : "", initial->labels[c]);
            continue;
        }
        if (kind < 0) continue;
        ++seen[kind];
        double scale = kind < 2 && initial->in_degrees && is_angle(f->sys, idx) ? DEGREE : 1.0;
        if (kind == 0) q[idx] = v[c] * scale;
        if (kind == 1) u[idx] = v[c] * scale;
        if (kind >= 2) z[(kind - 2) * r + idx] = v[c];
    }
    int rc = 0;
    if (n_bad)
        rc = tlbf_error_set(err, TLBF_EINVAL,
                            "%s: %d of its %d columns name no state of model '%s': %s%s (the "
                            "initial states of another model?)",
                            src, n_bad, initial->n_cols, tlbf_system_desc(f->sys)->name, bad,
                            n_bad > 4 ? ", ..." : "");
    if (!rc && notes && (seen[0] < n || seen[1] < n || seen[2] < r || seen[3] < r))
        tlbf_notes_add(notes,
                       "%s: %d of %d coordinates, %d of %d speeds, %d of %d activations and %d "
                       "of %d fibre lengths given; the others start at the model's defaults",
                       src, seen[0], n, seen[1], n, seen[2], r, seen[3], r);
    if (!rc) rc = tlbf_state_set_q(f->sys, st, q, err);
    if (!rc) rc = tlbf_state_set_u(f->sys, st, u, err);
    if (!rc) rc = tlbf_state_set_time(f->sys, st, t0, err);
    if (!rc) rc = tlbf_state_assemble(f->sys, st, err);
    free(q);
    free(u);
    return rc;
}

/* Fibre lengths: from the file, or (equilibrate, or none given) those in
 * fibre-tendon equilibrium at the state's activation and lengthening rate,
 * as OpenSim's solve_for_equilibrium_for_auxiliary_states does. Missing
 * activations start at the excitation. */
static int initial_fibres(fwd *f, tlbf_state *st, double *z, int equilibrate, tlbf_error *err)
{
    const int r = f->r;
    int rc = tlbf_muscle_paths(f->set, st, f->length, NULL, f->ldot, err);
    if (rc) return rc;
    const double t = tlbf_state_get_time(f->sys, st);
    for (int i = 0; i < r; ++i) {
        const int k = f->control_of[i];
        if (isnan(z[i])) z[i] = clamp01(k >= 0 ? tlbf_controls_value(f->controls, k, t) : 0.0);
        if (!equilibrate && !isnan(z[r + i])) continue;
        if (f->dynamics == TLBF_MUSCLE_DYNAMICS_OPENSIM2) {
            z[r + i] = fwd_thelen2_equilibrium(&f->thelen2[i], f->length[i], z[i]);
            continue;
        }
        tlbf_muscle_eval e;
        rc = tlbf_muscle_eval_equilibrium(tlbf_muscle_set_muscle(f->set, i), f->length[i],
                                          f->ldot[i], clamp01(z[i]), &e, err);
        if (rc) return rc;
        z[r + i] = e.fiber_length;
    }
    return 0;
}

/* ------------------------------------------------------------ output */

typedef struct fwd_out {
    tlbf_sto_writer states, forces, controls;
    int open_mask;
    double *row; /* 2n + 2r */
} fwd_out;

static int make_dir(const char *dir, tlbf_error *err)
{
    struct stat sb;
    if (stat(dir, &sb) == 0)
        return S_ISDIR(sb.st_mode)
            ? 0
            : tlbf_error_set(err, TLBF_EIO, "%s: is not a directory: cannot write results there",
                             dir);
    if (mkdir(dir, 0777) != 0)
        return tlbf_error_set(err, TLBF_EIO, "%s: cannot create the results directory (%s)", dir,
                              strerror(errno));
    return 0;
}

/* Column labels, OpenSim's names: C, C_u, then M.activation, M.fiber_length
 * per muscle; the forces and controls files name the muscles. */
static int open_outputs(const fwd *f, const char *dir, fwd_out *o, tlbf_forward_result *res,
                        tlbf_error *err)
{
    const int n = f->n, r = f->r, ns = 2 * n + 2 * r;
    const char *model = tlbf_system_desc(f->sys)->name;
    char **labels = calloc((size_t)ns, sizeof *labels);
    o->row = calloc((size_t)ns, sizeof *o->row);
    int rc = labels && o->row ? 0 : tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    for (int i = 0; !rc && i < n; ++i) {
        const char *c = tlbf_system_coordinate_name(f->sys, i);
        labels[i] = tlbf_strdup(c);
        labels[n + i] = malloc(strlen(c) + 3);
        if (labels[n + i]) sprintf(labels[n + i], "%s_u", c);
    }
    for (int i = 0; !rc && i < r; ++i) {
        const char *m = tlbf_muscle_set_desc(f->set, i)->name;
        labels[2 * n + 2 * i] = malloc(strlen(m) + 16);
        labels[2 * n + 2 * i + 1] = malloc(strlen(m) + 16);
        if (labels[2 * n + 2 * i]) sprintf(labels[2 * n + 2 * i], "%s.activation", m);
        if (labels[2 * n + 2 * i + 1]) sprintf(labels[2 * n + 2 * i + 1], "%s.fiber_length", m);
    }
    for (int i = 0; !rc && i < ns; ++i)
        if (!labels[i]) rc = tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    if (!rc) rc = make_dir(dir, err);
    snprintf(res->states_path, sizeof res->states_path, "%s/%s_states.sto", dir, model);
    snprintf(res->forces_path, sizeof res->forces_path, "%s/%s_forces.sto", dir, model);
    snprintf(res->controls_path, sizeof res->controls_path, "%s/%s_controls.sto", dir, model);
    char name[300];
    snprintf(name, sizeof name, "%s_states", model);
    if (!rc)
        rc = tlbf_sto_writer_open(&o->states, res->states_path, name, ns,
                                  (const char *const *)labels, 0, err);
    if (!rc) o->open_mask |= 1;
    /* the muscles' names are the last labels' prefixes: reuse them */
    const char **names = calloc((size_t)r, sizeof *names);
    for (int i = 0; !rc && names && i < r; ++i)
        names[i] = tlbf_muscle_set_desc(f->set, i)->name;
    if (!rc && !names) rc = tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    snprintf(name, sizeof name, "%s_forces", model);
    if (!rc) rc = tlbf_sto_writer_open(&o->forces, res->forces_path, name, r, names, 0, err);
    if (!rc) o->open_mask |= 2;
    snprintf(name, sizeof name, "%s_controls", model);
    if (!rc) rc = tlbf_sto_writer_open(&o->controls, res->controls_path, name, r, names, 0, err);
    if (!rc) o->open_mask |= 4;
    free(names);
    for (int i = 0; labels && i < ns; ++i)
        free(labels[i]);
    free(labels);
    return rc;
}

/* Close what is open, keeping the first error (a close patches nRows). */
static int close_outputs(fwd_out *o, int rc, tlbf_error *err)
{
    tlbf_error e2;
    tlbf_sto_writer *w[3] = {&o->states, &o->forces, &o->controls};
    for (int k = 0; k < 3; ++k)
        if (o->open_mask & (1 << k)) {
            int c = tlbf_sto_writer_close(w[k], rc ? &e2 : err);
            if (!rc) rc = c;
        }
    free(o->row);
    return rc;
}

/* One row of each file at st with states z. */
static int write_row(fwd *f, fwd_out *o, tlbf_state *st, const double *z, tlbf_error *err)
{
    const int n = f->n, r = f->r;
    int rc = fwd_eval(f, st, z, NULL, NULL, err);
    if (rc) return rc;
    const double t = tlbf_state_get_time(f->sys, st);
    tlbf_state_get_q(f->sys, st, o->row);
    tlbf_state_get_u(f->sys, st, o->row + n);
    for (int i = 0; i < r; ++i) {
        o->row[2 * n + 2 * i] = z[i];
        o->row[2 * n + 2 * i + 1] = z[r + i];
    }
    rc = tlbf_sto_writer_row(&o->states, t, o->row, err);
    if (!rc) rc = tlbf_sto_writer_row(&o->forces, t, f->force, err);
    if (!rc) rc = tlbf_sto_writer_row(&o->controls, t, f->excitation, err);
    return rc;
}

/* The output times: t0, every control node strictly inside, t1. */
static int output_times(const fwd *f, double t0, double t1, double **times, int *count,
                        tlbf_error *err)
{
    size_t total = 2;
    for (int i = 0; i < f->r; ++i)
        if (f->control_of[i] >= 0) total += (size_t)f->controls->n_nodes[f->control_of[i]];
    double *t = malloc(total * sizeof *t);
    if (!t) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    int k = 0;
    t[k++] = t0;
    for (int i = 0; i < f->r; ++i) {
        int c = f->control_of[i];
        for (int j = 0; c >= 0 && j < f->controls->n_nodes[c]; ++j) {
            double x = f->controls->t[c][j];
            if (x > t0 && x < t1) t[k++] = x;
        }
    }
    t[k++] = t1;
    /* sort and drop repeats (insertion sort: the nodes come nearly sorted) */
    for (int a = 1; a < k; ++a) {
        double x = t[a];
        int b = a - 1;
        while (b >= 0 && t[b] > x) {
            t[b + 1] = t[b];
            --b;
        }
        t[b + 1] = x;
    }
    int m = 0;
    for (int a = 0; a < k; ++a)
        if (m == 0 || t[a] > t[m - 1] + 1e-12 * fmax(1.0, fabs(t[a]))) t[m++] = t[a];
    *times = t;
    *count = m;
    return 0;
}

/* The end of the run: the given one, else the last control node. */
static double default_end(const tlbf_controls *c)
{
    double t = -INFINITY;
    for (int i = 0; i < c->n; ++i)
        if (c->n_nodes[i] > 0) t = fmax(t, c->t[i][c->n_nodes[i] - 1]);
    return t;
}

/* The integration, row by row; a failure keeps the rows written. */
static int integrate(fwd *f, fwd_out *o, tlbf_state *st, double *z, const double *times,
                     int n_times, const tlbf_forward_options *opt, tlbf_forward_result *res,
                     tlbf_error *err)
{
    tlbf_sb_integrator_options io = {opt->accuracy > 0 ? opt->accuracy : 1e-5, 0.0, 0.0};
    tlbf_integrator *it = NULL;
    tlbf_error_clear(&f->err);
    int rc = tlbf_integrator_create_aux(f->sys, st, &io, 2 * f->r, z, fwd_callback, f, &it, err);
    if (!rc)
        rc = tlbf_integrator_set_limits(it, &opt->limits, "forward simulation", times[n_times - 1],
                                        err);
    tlbf_run_limits lim = opt->limits;
    tlbf_run_limits_resolve(&lim);
    if (!rc) rc = write_row(f, o, st, z, err);
    if (!rc) res->rows = 1, res->t_start = res->t_reached = times[0];
    for (int k = 1; !rc && k < n_times; ++k) {
        if (res->rows >= lim.max_rows) {
            rc = tlbf_error_set(err, TLBF_EMAXITER,
                                "forward simulation: the row limit of %ld rows was reached at t "
                                "= %g s (raise max_rows: tlbf --max-rows N; docs/limits.md)",
                                lim.max_rows, res->t_reached);
            break;
        }
        rc = tlbf_integrator_step_to(it, times[k], err);
        if (rc && f->err.code && rc == f->err.code) {
            char why[sizeof err->message];
            snprintf(why, sizeof why, "%s", f->err.message);
            rc = tlbf_error_set(err, rc,
                                "forward simulation stopped between t = %.9g and %.9g s: %s",
                                res->t_reached, times[k], why);
        }
        if (!rc) rc = tlbf_integrator_get_z(it, z, err);
        if (!rc) rc = write_row(f, o, st, z, err);
        if (!rc) ++res->rows, res->t_reached = times[k];
    }
    if (it) {
        tlbf_integrator_stats(it, &res->steps, &res->evaluations);
        tlbf_integrator_free(it);
    }
    return rc;
}

int tlbf_forward_run(const tlbf_system *sys, const tlbf_controls *controls,
                     const tlbf_table *initial, const tlbf_forward_options *opt_in,
                     const char *out_dir, tlbf_forward_result *res, tlbf_notes *notes,
                     tlbf_error *err)
{
    if (!sys || !controls || !initial || !out_dir || !res)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_forward_run: NULL argument");
    tlbf_forward_options opt;
    if (opt_in)
        opt = *opt_in;
    else
        tlbf_forward_options_default(&opt);
    memset(res, 0, sizeof *res);
    const char *src = opt.states_source ? opt.states_source : "initial states";
    const double t0 = isnan(opt.t_start) ? (initial->n_rows ? initial->time[0] : 0.0) : opt.t_start;
    const double t1 = isnan(opt.t_end) ? default_end(controls) : opt.t_end;
    if (!isfinite(t0) || !isfinite(t1) || !(t1 > t0) || t1 - t0 > TLBF_MAX_DURATION)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "forward simulation: the run must go forward in time, not from t = "
                              "%g to %g s",
                              t0, t1);
    fwd f;
    fwd_out o;
    memset(&o, 0, sizeof o);
    tlbf_state *st = NULL;
    double *z = NULL, *times = NULL;
    int n_times = 0;
    int rc = fwd_init(&f, sys, controls, &opt, notes, err);
    res->dynamics = f.dynamics;
    if (!rc) rc = tlbf_state_create(sys, &st, err);
    if (!rc && !(z = calloc(2 * (size_t)f.r, sizeof *z)))
        rc = tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    if (!rc) rc = initial_state(&f, initial, src, t0, st, z, notes, err);
    if (!rc) rc = initial_fibres(&f, st, z, opt.equilibrate, err);
    if (!rc) rc = output_times(&f, t0, t1, &times, &n_times, err);
    if (!rc) rc = open_outputs(&f, out_dir, &o, res, err);
    if (!rc) rc = integrate(&f, &o, st, z, times, n_times, &opt, res, err);
    rc = close_outputs(&o, rc, err);
    free(times);
    free(z);
    tlbf_state_free(st);
    fwd_free(&f);
    return rc;
}
