/* momentarm_sweep.c - one coordinate swept with the muscles' lengths,
 * moment arms along the constraint manifold, isometric forces, capacities
 * and wrap contacts (docs/cli.md, "tlbf momentarms"; the quantities are
 * those of docs/math.md sec. 6.1). The numbers come from core/dynamics'
 * muscle set; what is here is the sweep, its checks and its files. */
#include "momentarm_sweep.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tlbf_io.h"
#include "tlbf_muscle.h"

#define DEG (3.14159265358979323846 / 180.0)
#define MAX_STORED_JUMPS 1000
#define MAX_PLOTTED 10

static int coupling_of(const tlbf_model_desc *d, int coord)
{
    for (int c = 0; c < d->n_couplings; ++c)
        if (d->couplings[c].active && d->couplings[c].dependent == coord) return c;
    return -1;
}

/* An unlocked independent coordinate of the system, by name: its system
 * index, or TLBF_EINVAL naming why not. `what` says which option. */
static int independent_coordinate(const tlbf_system *sys, const char *name, const char *what,
                                  tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    int c = tlbf_model_find_coordinate(d, name);
    if (c < 0) {
        char list[1024] = "";
        size_t used = 0;
        for (int i = 0; i < d->n_coords && used + 64 < sizeof list; ++i)
            used += (size_t)snprintf(list + used, sizeof list - used, "%s%s", i ? ", " : "",
                                     d->coords[i].name);
        return tlbf_error_set(err, TLBF_EINVAL, "%s: model %s has no coordinate '%s' (it has: %s)",
                              what, d->source ? d->source : d->name, name, list);
    }
    if (d->coords[c].locked)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: coordinate '%s' is locked in this model (variant) and cannot "
                              "move",
                              what, name);
    int si = tlbf_system_coordinate_of_desc(sys, c);
    int cp = coupling_of(d, c);
    if (cp >= 0 || si < 0 || tlbf_system_coordinate_is_dependent(sys, si))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: coordinate '%s' is dependent (it follows coupling '%s'): give "
                              "an independent coordinate; dependents move with their couplings",
                              what, name, cp >= 0 ? d->couplings[cp].name : "?");
    return si;
}

/* Next comma-separated name of *list into buf; 0 at the end. */
static int next_name(const char **list, char *buf, size_t size)
{
    const char *s = *list;
    while (*s == ',' || *s == ' ')
        ++s;
    if (!*s) return 0;
    size_t len = strcspn(s, ", ");
    snprintf(buf, size, "%.*s", (int)(len < size ? len : size - 1), s);
    *list = s + len;
    return 1;
}

int tlbf_ma_check_options(const tlbf_system *sys, const tlbf_ma_options *opt, tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    if (opt->steps < 1 || opt->steps > 1000000)
        return tlbf_error_set(err, TLBF_EINVAL, "--steps: %d is not between 1 and 1000000",
                              opt->steps);
    int si = independent_coordinate(sys, opt->coordinate, "--coord", err);
    if (si < 0) return si;
    int c = tlbf_system_coordinate_desc(sys, si);
    if (d->coords[c].motion == TLBF_MOTION_TRANSLATIONAL)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "--coord: coordinate '%s' is translational; --from/--to are degrees "
                              "of a rotational coordinate",
                              opt->coordinate);
    for (int k = 0; k < opt->n_set; ++k) {
        int sk = independent_coordinate(sys, opt->set_names[k], "--set", err);
        if (sk < 0) return sk;
        if (sk == si)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "--set: '%s' is the swept coordinate (--coord); it cannot also "
                                  "be held",
                                  opt->set_names[k]);
    }
    if (d->n_muscles == 0)
        return tlbf_error_set(err, TLBF_EINVAL, "model %s has no muscles",
                              d->source ? d->source : d->name);
    char name[256];
    const char *list = opt->muscles ? opt->muscles : "";
    while (next_name(&list, name, sizeof name))
        if (tlbf_model_find_muscle(d, name) < 0)
            return tlbf_error_set(err, TLBF_EINVAL, "--muscles: model %s has no muscle '%s'",
                                  d->source ? d->source : d->name, name);
    return 0;
}

/* 1 if `name` is in the comma-separated list. */
static int listed(const char *list, const char *name)
{
    char buf[256];
    while (next_name(&list, buf, sizeof buf))
        if (!strcmp(buf, name)) return 1;
    return 0;
}

int tlbf_ma_keep_muscles(tlbf_model_desc *d, const char *muscles)
{
    const int all = d->n_muscles;
    if (!muscles || !muscles[0]) return all;
    int kept = 0;
    for (int m = 0; m < all; ++m) {
        if (!listed(muscles, d->muscles[m].name)) continue;
        /* stable: the kept ones move to the front in description order */
        tlbf_muscle_desc keep = d->muscles[m];
        memmove(d->muscles + kept + 1, d->muscles + kept, (size_t)(m - kept) * sizeof keep);
        d->muscles[kept++] = keep;
    }
    d->n_muscles = kept;
    return all;
}

/* The selected muscles' indices (set order = description order). */
static int select_muscles(const tlbf_model_desc *d, const char *muscles, int *index)
{
    int r = 0;
    char name[256];
    const char *list = muscles ? muscles : "";
    while (next_name(&list, name, sizeof name)) {
        int m = tlbf_model_find_muscle(d, name), seen = 0;
        for (int k = 0; k < r; ++k)
            seen |= index[k] == m;
        if (m >= 0 && !seen) index[r++] = m;
    }
    if (r == 0)
        for (int m = 0; m < d->n_muscles; ++m)
            index[r++] = m;
    return r;
}

/* Names of muscle m's wraps as the engine sees them: its wraps whose object
 * is active, in path order. */
static void wrap_labels(const tlbf_model_desc *d, int m, int n_wraps, char **out)
{
    const tlbf_muscle_desc *md = &d->muscles[m];
    int w = 0;
    for (int k = 0; k < md->n_wraps && w < n_wraps; ++k) {
        int o = md->wraps[k].wrap_object;
        if (o >= 0 && o < d->n_wrap_objects && d->wrap_objects[o].active)
            out[w++] = tlbf_strdup(d->wrap_objects[o].name);
    }
    for (char buf[32]; w < n_wraps; ++w) {
        snprintf(buf, sizeof buf, "wrap%d", w + 1);
        out[w] = tlbf_strdup(buf);
    }
}

static int alloc_result(tlbf_ma_result *res, const tlbf_model_desc *d, tlbf_muscle_set *set,
                        const int *index, int r, int n_samples, tlbf_error *err)
{
    res->n_samples = n_samples;
    res->r = r;
    const size_t nr = (size_t)n_samples * (size_t)r;
    res->names = calloc((size_t)r, sizeof *res->names);
    res->q = calloc((size_t)n_samples, sizeof *res->q);
    res->length = calloc(nr, sizeof(double));
    res->moment_arm = calloc(nr, sizeof(double));
    res->iso_force = calloc(nr, sizeof(double));
    res->capacity = calloc(nr, sizeof(double));
    res->wrap_offset = calloc((size_t)r + 1, sizeof(int));
    res->jumps = calloc(MAX_STORED_JUMPS, sizeof *res->jumps);
    res->length_jumps = calloc(MAX_STORED_JUMPS, sizeof *res->length_jumps);
    if (!res->names || !res->q || !res->length || !res->moment_arm || !res->iso_force ||
        !res->capacity || !res->wrap_offset || !res->jumps || !res->length_jumps)
        return tlbf_error_set(err, TLBF_ENOMEM, "momentarms: out of memory");
    for (int i = 0; i < r; ++i) {
        tlbf_muscle_summary s;
        int rc = tlbf_muscle_set_summary(set, index[i], &s, err);
        if (rc) return rc;
        res->names[i] = tlbf_strdup(d->muscles[index[i]].name);
        res->wrap_offset[i + 1] = res->wrap_offset[i] + s.n_wraps;
    }
    const int nw = res->wrap_offset[r];
    res->wrap_names = calloc((size_t)nw + 1, sizeof *res->wrap_names);
    res->contact = calloc((size_t)n_samples * (size_t)nw + 1, 1);
    if (!res->wrap_names || !res->contact)
        return tlbf_error_set(err, TLBF_ENOMEM, "momentarms: out of memory");
    for (int i = 0; i < r; ++i)
        wrap_labels(d, index[i], res->wrap_offset[i + 1] - res->wrap_offset[i],
                    res->wrap_names + res->wrap_offset[i]);
    return 0;
}

/* Workspaces of one sweep, sized once (no allocation per sample). */
typedef struct sweep_work {
    double *q, *u, *length, *arms, *column;
    unsigned long long *mask;
} sweep_work;

static void work_free(sweep_work *w)
{
    free(w->q);
    free(w->u);
    free(w->length);
    free(w->arms);
    free(w->column);
    free(w->mask);
}

static int work_alloc(sweep_work *w, int n, int r_all, int p, int n_samples, int r, tlbf_error *err)
{
    w->q = calloc((size_t)n + 1, sizeof(double));
    w->u = calloc((size_t)n + 1, sizeof(double));
    w->length = calloc((size_t)r_all, sizeof(double));
    w->arms = calloc((size_t)r_all * (size_t)(p > 0 ? p : 1), sizeof(double));
    w->column = calloc((size_t)n_samples * (size_t)r, sizeof(double));
    w->mask = calloc((size_t)n_samples * (size_t)r, sizeof *w->mask);
    if (!w->q || !w->u || !w->length || !w->arms || !w->column || !w->mask)
        return tlbf_error_set(err, TLBF_ENOMEM, "momentarms: out of memory");
    return 0;
}

/* One sample: the configuration with the swept value, every output of it. */
static int sample(tlbf_muscle_set *set, tlbf_state *st, const sweep_work *w, int swept, int col,
                  const int *index, int k, tlbf_ma_result *res, tlbf_error *err)
{
    const tlbf_system *sys = tlbf_muscle_set_system(set);
    const int r_all = tlbf_muscle_set_count(set), r = res->r, nw = res->wrap_offset[r];
    w->q[swept] = res->q[k];
    int rc = tlbf_state_set_q(sys, st, w->q, err);
    if (!rc) rc = tlbf_state_assemble(sys, st, err);
    if (!rc) rc = tlbf_muscle_moment_arms(set, st, w->length, w->arms, err);
    for (int i = 0; !rc && i < r; ++i) {
        const int m = index[i];
        res->length[k * r + i] = w->length[m];
        res->moment_arm[k * r + i] = w->arms[m + r_all * col];
        w->column[k * r + i] = w->arms[m + r_all * col];
        w->mask[k * r + i] = tlbf_muscle_path_contact_mask(set, m);
        int n_wraps = 0;
        const int *flags = tlbf_muscle_path_contacts(set, m, &n_wraps);
        for (int j = 0; flags && j < n_wraps && j < res->wrap_offset[i + 1] - res->wrap_offset[i];
             ++j)
            res->contact[(size_t)k * (size_t)nw + (size_t)(res->wrap_offset[i] + j)] =
                flags[j] != 0;
    }
    /* isometric: zero velocity, full activation, rigid tendon; a length the
     * muscle cannot take (fibre not positive) leaves NaN and a note */
    for (int i = 0; !rc && i < r; ++i) {
        tlbf_muscle_eval ev;
        tlbf_error ferr = {0};
        const int x = k * r + i;
        if (tlbf_muscle_eval_rigid(tlbf_muscle_set_muscle(set, index[i]), res->length[x], 0.0, 1.0,
                                   &ev, &ferr)) {
            res->iso_force[x] = res->capacity[x] = NAN;
            if (!res->n_force_failures++)
                snprintf(res->force_message, sizeof res->force_message, "%s = %.6g deg: %s",
                         res->coordinate, res->q[k] / DEG, ferr.message);
            continue;
        }
        res->iso_force[x] = ev.isometric_force;
        res->capacity[x] = res->moment_arm[x] * ev.isometric_force;
    }
    if (rc) tlbf_error_prefix(err, "momentarms: %s = %.6g deg: ", res->coordinate, res->q[k] / DEG);
    return rc;
}

static int run_samples(tlbf_muscle_set *set, const tlbf_ma_options *opt, const int *index,
                       tlbf_ma_result *res, tlbf_error *err)
{
    const tlbf_system *sys = tlbf_muscle_set_system(set);
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    const int n = tlbf_system_n(sys), p = tlbf_muscle_set_n_independent(set);
    const int swept = tlbf_system_find_coordinate(sys, opt->coordinate);
    int col = -1;
    for (int k = 0; k < p; ++k)
        if (tlbf_muscle_set_independent(set, k) == swept) col = k;
    if (col < 0)
        return tlbf_error_set(err, TLBF_EINVAL, "--coord: '%s' is not an independent coordinate",
                              opt->coordinate);
    sweep_work w;
    memset(&w, 0, sizeof w);
    tlbf_state *st = NULL;
    int rc = work_alloc(&w, n, tlbf_muscle_set_count(set), p, res->n_samples, res->r, err);
    if (!rc) rc = tlbf_state_create(sys, &st, err);
    if (!rc) {
        tlbf_state_get_q(sys, st, w.q);
        rc = tlbf_state_set_u(sys, st, w.u, err); /* at rest: isometric forces */
    }
    for (int k = 0; !rc && k < opt->n_set; ++k) {
        int si = tlbf_system_find_coordinate(sys, opt->set_names[k]);
        int c = tlbf_system_coordinate_desc(sys, si);
        w.q[si] = d->coords[c].motion == TLBF_MOTION_TRANSLATIONAL ? opt->set_values[k]
                                                                   : opt->set_values[k] * DEG;
    }
    for (int k = 0; !rc && k < res->n_samples; ++k)
        rc = sample(set, st, &w, swept, col, index, k, res, err);
    if (!rc) {
        tlbf_continuity_options co = {0, 0};
        int nj = tlbf_moment_arm_jumps(res->n_samples, res->r, 1, w.column, w.mask, &co, res->jumps,
                                       MAX_STORED_JUMPS, err);
        if (nj < 0) rc = nj;
        res->n_jumps = nj > 0 ? nj : 0;
        res->n_stored = res->n_jumps < MAX_STORED_JUMPS ? res->n_jumps : MAX_STORED_JUMPS;
        for (int j = 0; j < res->n_stored; ++j)
            res->n_defects += !res->jumps[j].contact_changed;
    }
    if (!rc) {
        /* the same rule on the lengths: a length is continuous where a path
         * rolls onto or off a surface, so a length jump is either a wrap
         * engaging at a finite depth (OpenSim's quadrant and range rules, at
         * a contact change) or a defect (none changed) */
        tlbf_continuity_options co = {0, 0};
        int nj = tlbf_moment_arm_jumps(res->n_samples, res->r, 1, res->length, w.mask, &co,
                                       res->length_jumps, MAX_STORED_JUMPS, err);
        if (nj < 0) rc = nj;
        res->n_length_jumps = nj > 0 ? nj : 0;
        res->n_length_stored =
            res->n_length_jumps < MAX_STORED_JUMPS ? res->n_length_jumps : MAX_STORED_JUMPS;
    }
    tlbf_state_free(st);
    work_free(&w);
    return rc;
}

int tlbf_ma_sweep(const tlbf_system *sys, const tlbf_ma_options *opt, const char *variant,
                  tlbf_ma_result *res, tlbf_error *err)
{
    memset(res, 0, sizeof *res);
    int rc = tlbf_ma_check_options(sys, opt, err);
    if (rc) return rc;
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    res->variant = tlbf_strdup(variant ? variant : "");
    res->coordinate = tlbf_strdup(opt->coordinate);
    int *index = calloc((size_t)d->n_muscles, sizeof *index);
    tlbf_muscle_set *set = NULL;
    if (!index || !res->variant || !res->coordinate) {
        free(index);
        return tlbf_error_set(err, TLBF_ENOMEM, "momentarms: out of memory");
    }
    const int r = select_muscles(d, opt->muscles, index);
    rc = tlbf_muscle_set_create(sys, opt->engine, &set, err);
    if (!rc) rc = alloc_result(res, d, set, index, r, opt->steps + 1, err);
    for (int k = 0; !rc && k <= opt->steps; ++k)
        res->q[k] = (opt->from_deg + (opt->to_deg - opt->from_deg) * k / opt->steps) * DEG;
    if (!rc) rc = run_samples(set, opt, index, res, err);
    tlbf_muscle_set_free(set);
    free(index);
    return rc;
}

void tlbf_ma_result_free(tlbf_ma_result *res)
{
    for (int i = 0; res->names && i < res->r; ++i)
        free(res->names[i]);
    for (int w = 0; res->wrap_names && res->wrap_offset && w < res->wrap_offset[res->r]; ++w)
        free(res->wrap_names[w]);
    free(res->names);
    free(res->wrap_names);
    free(res->variant);
    free(res->coordinate);
    free(res->q);
    free(res->length);
    free(res->moment_arm);
    free(res->iso_force);
    free(res->capacity);
    free(res->wrap_offset);
    free(res->contact);
    free(res->jumps);
    free(res->length_jumps);
    memset(res, 0, sizeof *res);
}

int tlbf_ma_write_csv(const char *path, const tlbf_ma_result *res, tlbf_error *err)
{
    FILE *f = fopen(path, "w");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot write: %s", path, strerror(errno));
    const int r = res->r, nw = res->wrap_offset[r];
    fprintf(f, "%s_deg,%s_rad", res->coordinate, res->coordinate);
    for (int i = 0; i < r; ++i)
        fprintf(f, ",%s_length,%s_moment_arm,%s_isometric_force,%s_capacity", res->names[i],
                res->names[i], res->names[i], res->names[i]);
    for (int i = 0; i < r; ++i)
        for (int w = res->wrap_offset[i]; w < res->wrap_offset[i + 1]; ++w)
            fprintf(f, ",%s_contact_%s", res->names[i], res->wrap_names[w]);
    fputc('\n', f);
    for (int k = 0; k < res->n_samples; ++k) {
        fprintf(f, "%.12g,%.17g", res->q[k] / DEG, res->q[k]);
        for (int i = 0; i < r; ++i) {
            const int x = k * r + i;
            fprintf(f, ",%.17g,%.17g,%.17g,%.17g", res->length[x], res->moment_arm[x],
                    res->iso_force[x], res->capacity[x]);
        }
        for (int w = 0; w < nw; ++w)
            fprintf(f, ",%d", res->contact[(size_t)k * (size_t)nw + (size_t)w]);
        fputc('\n', f);
    }
    int bad = ferror(f);
    if (fclose(f) || bad)
        return tlbf_error_set(err, TLBF_EIO, "%s: write failed (disk full?)", path);
    return 0;
}

static json_t *jumps_json(const tlbf_ma_result *res, const tlbf_moment_arm_jump *jumps, int n)
{
    json_t *js = json_array();
    for (int j = 0; j < n; ++j) {
        const tlbf_moment_arm_jump *jp = &jumps[j];
        json_t *x = json_object();
        json_object_set_new(x, "step", json_integer(jp->step));
        json_object_set_new(x, "angle_deg", json_real(res->q[jp->step] / DEG));
        json_object_set_new(x, "muscle", json_string(res->names[jp->muscle]));
        json_object_set_new(x, "before", json_real(jp->before));
        json_object_set_new(x, "after", json_real(jp->after));
        json_object_set_new(x, "contact_changed", json_boolean(jp->contact_changed));
        json_array_append_new(js, x);
    }
    return js;
}

json_t *tlbf_ma_summary_json(const tlbf_ma_result *res)
{
    json_t *o = json_object(), *ms = json_array();
    json_object_set_new(o, "variant", json_string(res->variant ? res->variant : ""));
    json_object_set_new(o, "coordinate", json_string(res->coordinate));
    json_object_set_new(o, "samples", json_integer(res->n_samples));
    json_object_set_new(o, "from_deg", json_real(res->q[0] / DEG));
    json_object_set_new(o, "to_deg", json_real(res->q[res->n_samples - 1] / DEG));
    for (int i = 0; i < res->r; ++i) {
        double lo = INFINITY, hi = -INFINITY;
        for (int k = 0; k < res->n_samples; ++k) {
            double v = res->moment_arm[k * res->r + i];
            lo = v < lo ? v : lo;
            hi = v > hi ? v : hi;
        }
        json_t *m = json_object();
        json_object_set_new(m, "name", json_string(res->names[i]));
        json_object_set_new(m, "moment_arm_min", json_real(lo));
        json_object_set_new(m, "moment_arm_max", json_real(hi));
        json_array_append_new(ms, m);
    }
    json_object_set_new(o, "muscles", ms);
    json_object_set_new(o, "jumps", jumps_json(res, res->jumps, res->n_stored));
    json_object_set_new(o, "length_jumps",
                        jumps_json(res, res->length_jumps, res->n_length_stored));
    json_object_set_new(o, "n_length_jumps", json_integer(res->n_length_jumps));
    json_object_set_new(o, "n_jumps", json_integer(res->n_jumps));
    json_object_set_new(o, "n_jumps_without_contact_change", json_integer(res->n_defects));
    json_object_set_new(o, "n_force_failures", json_integer(res->n_force_failures));
    if (res->n_force_failures)
        json_object_set_new(o, "first_force_failure", json_string(res->force_message));
    return o;
}

/* Index in run `run` of plotted muscle name, or -1. */
static int muscle_in(const tlbf_ma_result *run, const char *name)
{
    for (int i = 0; i < run->r; ++i)
        if (!strcmp(run->names[i], name)) return i;
    return -1;
}

int tlbf_ma_plot(const char *base, const char *title, int n_runs, const tlbf_ma_result *runs,
                 const char *muscles, tlbf_error *err)
{
    /* which of the first run's muscles: the deltoids (Fig. 9) when no
     * selection was given and the model has them, else the first ten */
    static const char *deltoids[] = {"DELT1", "DELT2", "DELT3"};
    int pick[MAX_PLOTTED], plotted = 0;
    for (int k = 0; !(muscles && muscles[0]) && k < 3; ++k)
        if (muscle_in(&runs[0], deltoids[k]) >= 0)
            pick[plotted++] = muscle_in(&runs[0], deltoids[k]);
    if (plotted == 0)
        for (; plotted < runs[0].r && plotted < MAX_PLOTTED; ++plotted)
            pick[plotted] = plotted;
    const int n_series = plotted * n_runs;
    tlbf_plot_series *s = calloc((size_t)(3 * n_series) + 1, sizeof *s);
    double *y = calloc((size_t)3 * (size_t)n_series * (size_t)runs[0].n_samples + 1, sizeof *y);
    double *x = calloc((size_t)n_runs * (size_t)runs[0].n_samples + 1, sizeof *x);
    char(*labels)[96] = calloc((size_t)n_series + 1, sizeof *labels);
    if (!s || !y || !x || !labels) {
        free(s);
        free(y);
        free(x);
        free(labels);
        return tlbf_error_set(err, TLBF_ENOMEM, "momentarms: out of memory");
    }
    int used = 0;
    const int ns = runs[0].n_samples;
    for (int v = 0; v < n_runs; ++v) {
        const tlbf_ma_result *run = &runs[v];
        const int nk = run->n_samples < ns ? run->n_samples : ns;
        for (int k = 0; k < nk; ++k)
            x[v * ns + k] = run->q[k] / DEG;
        for (int m = 0; m < plotted; ++m) {
            const int i = muscle_in(run, runs[0].names[pick[m]]);
            if (i < 0) continue;
            snprintf(labels[used], sizeof labels[used], "%s%s%s", run->names[i],
                     run->variant[0] ? " " : "", run->variant);
            for (int q = 0; q < 3; ++q) {
                const double *src = q == 0 ? run->moment_arm
                    : q == 1               ? run->iso_force
                                           : run->capacity;
                double *dst = y + ((size_t)q * (size_t)n_series + (size_t)used) * (size_t)ns;
                for (int k = 0; k < nk; ++k)
                    dst[k] = src[k * run->r + i] * (q == 0 ? 1000.0 : 1.0);
                tlbf_plot_series *t = &s[q * n_series + used];
                t->x = x + v * ns;
                t->y = dst;
                t->n = nk;
                t->label = labels[used];
                t->color = 1 + m % 9;
                t->style = 1 + v % 4;
            }
            ++used;
        }
    }
    char xlabel[160];
    snprintf(xlabel, sizeof xlabel, "%s (deg)", runs[0].coordinate);
    tlbf_plot_panel panels[3] = {
        {"moment arms", xlabel, "moment arm (mm)", used, s},
        {"isometric forces at full activation", xlabel, "force (N)", used, s + n_series},
        {"moment-generating capacities r F_iso", xlabel, "capacity (N m)", used, s + 2 * n_series},
    };
    int rc = tlbf_plot_write(base, title, 3, panels, 0, 0, err);
    free(s);
    free(y);
    free(x);
    free(labels);
    return rc;
}
