/* scenario_output.c - what a scenario run writes into its output folder
 * (docs/control.md): per variant the _q/_u/_task/_tau/_lambda/_checks .sto
 * files and the _response figure, the overlay figure and summary.json. Every
 * file name is the folder joined with a name the reader or the run checked
 * with tlbf_output_name_check, so nothing lands outside the folder. */
#define _POSIX_C_SOURCE 200809L
#include "scenario_internal.h"

#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* ---------------------------------------------------------------- outputs */

static char *path_join(const char *dir, const char *a, const char *b)
{
    size_t n = strlen(dir) + strlen(a) + strlen(b) + 3;
    char *p = malloc(n);
    if (p) snprintf(p, n, "%s/%s%s", dir, a, b);
    return p;
}

static int open_writer(tlbf_sto_writer *w, const char *dir, const char *variant, const char *what,
                       const char *name, int n, char **labels, tlbf_error *err)
{
    char sfx[64];
    snprintf(sfx, sizeof sfx, "_%s.sto", what);
    char *p = path_join(dir, variant, sfx);
    if (!p) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    int rc = tlbf_sto_writer_open(w, p, name, n, (const char *const *)labels, 0, err);
    free(p);
    return rc;
}

static char **make_labels(int n, const char *fmt1, char **names, const char *sfx)
{
    char **l = calloc((size_t)n + 1, sizeof(char *));
    if (!l) return NULL;
    for (int i = 0; i < n; ++i) {
        char buf[256];
        snprintf(buf, sizeof buf, fmt1, names[i], sfx);
        size_t len = strlen(buf) + 1;
        l[i] = malloc(len);
        if (l[i]) memcpy(l[i], buf, len);
    }
    return l;
}

static void free_labels(char **l, int n)
{
    if (!l) return;
    for (int i = 0; i < n; ++i)
        free(l[i]);
    free(l);
}

/* Muscle actuation: _activations (the applied activations, one column per
 * muscle) and _qp (the QP per sample: status, feasible, reserves used, U,
 * the residual of (45) left, the muscles' own shortfall, the certificate,
 * the task acceleration error, the torque actuators' and reserves'
 * generalized forces). */
static int open_muscle_writers(scenario_writers *w, scenario_run *r, const char *dir,
                               tlbf_error *err)
{
    const scenario_muscles *m = r->mus;
    int na = m->n_tq + m->n_res, nq = 8 + na;
    /* with activation dynamics the QP's command follows (<muscle>_command) */
    int dyn = r->sc->activation_time_constant > 0, nac = dyn ? 2 * m->r : m->r;
    char **la = calloc(2 * (size_t)m->r + 1, sizeof(char *));
    char **lq = calloc((size_t)nq + 1, sizeof(char *));
    int rc = la && lq ? 0 : tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    static const char *const head[8] = {"status", "feasible",        "reserves_used",
                                        "effort", "residual",        "muscle_shortfall",
                                        "kkt",    "task_accel_error"};
    for (int i = 0; !rc && i < m->r; ++i) {
        char b[256];
        la[i] = tlbf_strdup(tlbf_muscle_set_desc(m->set, i)->name);
        snprintf(b, sizeof b, "%s_command", tlbf_muscle_set_desc(m->set, i)->name);
        la[m->r + i] = tlbf_strdup(b);
    }
    for (int i = 0; !rc && i < 8; ++i)
        lq[i] = tlbf_strdup(head[i]);
    for (int j = 0; !rc && j < na; ++j) {
        char b[256];
        snprintf(b, sizeof b, "%s_%s", tlbf_system_coordinate_name(r->sys, m->act_coord[j]),
                 j < m->n_tq ? "torque" : "reserve");
        lq[8 + j] = tlbf_strdup(b);
    }
    char name[160];
    snprintf(name, sizeof name, "%s %s activations", r->sc->name, r->vlabel);
    if (!rc) rc = open_writer(&w->activations, dir, r->vlabel, "activations", name, nac, la, err);
    snprintf(name, sizeof name, "%s %s activation QP", r->sc->name, r->vlabel);
    if (!rc) rc = open_writer(&w->qp, dir, r->vlabel, "qp", name, nq, lq, err);
    if (!rc) w->have_muscles = 1;
    free_labels(la, 2 * m->r);
    free_labels(lq, nq);
    return rc;
}

int tlbf_scn_writers_open(scenario_writers *w, scenario_run *r, const char *dir, tlbf_error *err)
{
    memset(w, 0, sizeof *w);
    const tlbf_model_desc *d = tlbf_system_desc(r->sys);
    int nd = d->n_coords, n = r->n, k = r->k, mc = r->mc;
    char **dnames = calloc((size_t)nd + 1, sizeof(char *));
    char **snames = calloc((size_t)n + 1, sizeof(char *));
    char **cnames = calloc((size_t)mc + 1, sizeof(char *));
    if (!dnames || !snames || !cnames) {
        free(dnames);
        free(snames);
        free(cnames);
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    }
    for (int i = 0; i < nd; ++i)
        dnames[i] = d->coords[i].name;
    for (int i = 0; i < n; ++i)
        snames[i] = (char *)tlbf_system_coordinate_name(r->sys, i);
    char rowbuf[32];
    for (int j = 0; j < mc; ++j) {
        int c = tlbf_system_constraint_coupling(r->sys, j);
        cnames[j] = c >= 0 && d->couplings[c].name ? d->couplings[c].name : NULL;
        if (!cnames[j]) {
            snprintf(rowbuf, sizeof rowbuf, "constraint%d", j);
            cnames[j] = rowbuf;
        }
    }
    int rc = 0;
    char name[160];
    char **lq = make_labels(nd, "%s%s", dnames, "");
    snprintf(name, sizeof name, "%s %s coordinates", r->sc->name, r->vlabel);
    if (!rc) rc = open_writer(&w->q, dir, r->vlabel, "q", name, nd, lq, err);
    snprintf(name, sizeof name, "%s %s speeds", r->sc->name, r->vlabel);
    if (!rc) rc = open_writer(&w->u, dir, r->vlabel, "u", name, nd, lq, err);
    free_labels(lq, nd);
    /* task: per row value, desired, error, closed-form error deviation */
    char **lt = calloc(4 * (size_t)k + 1, sizeof(char *));
    if (lt) {
        static const char *sf[4] = {"", "_desired", "_error", "_error_minus_closed_form"};
        for (int i = 0; i < k; ++i)
            for (int s = 0; s < 4; ++s) {
                char b[256];
                snprintf(b, sizeof b, "%s%s", r->row_names[i], sf[s]);
                lt[4 * i + s] = malloc(strlen(b) + 1);
                if (lt[4 * i + s]) strcpy(lt[4 * i + s], b);
            }
    }
    snprintf(name, sizeof name, "%s %s task", r->sc->name, r->vlabel);
    if (!rc)
        rc = lt ? open_writer(&w->task, dir, r->vlabel, "task", name, 4 * k, lt, err)
                : tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    free_labels(lt, 4 * k);
    char **ltau = make_labels(n, "%s%s", snames, "_moment");
    snprintf(name, sizeof name, "%s %s generalized forces", r->sc->name, r->vlabel);
    if (!rc) rc = open_writer(&w->tau, dir, r->vlabel, "tau", name, n, ltau, err);
    free_labels(ltau, n);
    if (mc > 0) {
        char **ll = make_labels(mc, "%s%s", cnames, "");
        snprintf(name, sizeof name, "%s %s constraint multipliers", r->sc->name, r->vlabel);
        if (!rc) rc = open_writer(&w->lambda, dir, r->vlabel, "lambda", name, mc, ll, err);
        if (!rc) w->have_lambda = 1;
        free_labels(ll, mc);
    }
    char *lc[5] = {"max_abs_constraint_error", "max_abs_passive_torque", "max_abs_lambda_mismatch",
                   "max_abs_task_accel_error", "max_abs_closed_form_error"};
    snprintf(name, sizeof name, "%s %s checks", r->sc->name, r->vlabel);
    if (!rc) rc = open_writer(&w->checks, dir, r->vlabel, "checks", name, 5, lc, err);
    if (!rc && r->mus) rc = open_muscle_writers(w, r, dir, err);
    free(dnames);
    free(snames);
    free(cnames);
    w->open = 1;
    return rc;
}

void tlbf_scn_writers_close(scenario_writers *w)
{
    if (!w->open) return;
    tlbf_error e = {0};
    if (w->q.f) tlbf_sto_writer_close(&w->q, &e);
    if (w->u.f) tlbf_sto_writer_close(&w->u, &e);
    if (w->task.f) tlbf_sto_writer_close(&w->task, &e);
    if (w->tau.f) tlbf_sto_writer_close(&w->tau, &e);
    if (w->have_lambda && w->lambda.f) tlbf_sto_writer_close(&w->lambda, &e);
    if (w->checks.f) tlbf_sto_writer_close(&w->checks, &e);
    if (w->activations.f) tlbf_sto_writer_close(&w->activations, &e);
    if (w->qp.f) tlbf_sto_writer_close(&w->qp, &e);
    w->open = 0;
}

/* ------------------------------------------------------------------ plots */

/* <variant>_activations: the applied activations, and the residual of (45)
 * the QP left (0 wherever the muscles met the law). */
static int plot_muscles(const scenario_run *r, const char *dir, tlbf_error *err)
{
    const scenario_muscles *m = r->mus;
    int ns = m->ns, nr = m->r;
    if (ns < 2) return 0;
    double *ys = calloc((size_t)ns * nr + 1, sizeof(double));
    tlbf_plot_series *s1 = calloc((size_t)nr + 1, sizeof *s1);
    if (!ys || !s1) {
        free(ys);
        free(s1);
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    }
    for (int i = 0; i < nr; ++i) {
        double *y = ys + (size_t)i * ns;
        for (int k = 0; k < ns; ++k)
            y[k] = m->sa[(size_t)k * nr + i];
        s1[i] = (tlbf_plot_series){m->st,  y,         ns, tlbf_muscle_set_desc(m->set, i)->name,
                                   i % 10, 1 + i / 10};
    }
    tlbf_plot_series s2 = {m->st, m->sres, ns, "max |G tau - rhs| the muscles leave", 2, 1};
    tlbf_plot_panel p[2] = {{"Muscle activations", "time (s)", "activation", nr, s1},
                            {"Muscle shortfall in (45)", "time (s)", "N m, N", 1, &s2}};
    char title[256];
    snprintf(title, sizeof title, "%s - variant %s - muscle actuation", r->sc->name, r->vlabel);
    char *base = path_join(dir, r->vlabel, "_activations");
    int rc = base ? tlbf_plot_write(base, title, 2, p, 0, 0, err)
                  : tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    free(base);
    free(ys);
    free(s1);
    return rc;
}

int tlbf_scn_plots_variant(const scenario_run *r, const tlbf_variant_result *vr, const char *dir,
                           tlbf_error *err)
{
    if (r->mus) {
        int rc = plot_muscles(r, dir, err);
        if (rc) return rc;
    }
    int k = r->k, n = r->n, ns = vr->n_samples;
    if (ns < 2) return 0;
    double *xs = calloc((size_t)ns * (2 * k + n) + 1, sizeof(double));
    tlbf_plot_series *s1 = calloc(2 * (size_t)k + 1, sizeof *s1),
                     *s2 = calloc((size_t)n + 1, sizeof *s2);
    if (!xs || !s1 || !s2) {
        free(xs);
        free(s1);
        free(s2);
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    }
    char(*lab)[96] = calloc(2 * (size_t)k + n + 1, sizeof *lab);
    int n1 = 0, n2 = 0;
    for (int i = 0; i < k && lab; ++i) {
        double *y = xs + (size_t)(2 * i) * ns, *yd = xs + (size_t)(2 * i + 1) * ns;
        for (int s = 0; s < ns; ++s) {
            y[s] = vr->x[(size_t)s * k + i];
            yd[s] = vr->xd[(size_t)s * k + i];
        }
        snprintf(lab[2 * i], 96, "%s", r->row_names[i]);
        snprintf(lab[2 * i + 1], 96, "%s desired", r->row_names[i]);
        s1[n1++] = (tlbf_plot_series){vr->t, y, ns, lab[2 * i], i % 10, 1};
        s1[n1++] = (tlbf_plot_series){vr->t, yd, ns, NULL, i % 10, 3};
    }
    for (int j = 0, c = 0; j < n && lab; ++j) {
        int passive = 0;
        for (int a = 0; a < r->np; ++a)
            passive |= r->pidx[a] == j;
        if (passive) continue;
        double *y = xs + (size_t)(2 * k + j) * ns;
        for (int s = 0; s < ns; ++s)
            y[s] = vr->tau[(size_t)s * n + j];
        snprintf(lab[2 * k + j], 96, "%s", tlbf_system_coordinate_name(r->sys, j));
        s2[n2++] = (tlbf_plot_series){vr->t, y, ns, lab[2 * k + j], c % 10, 1 + (c / 10)};
        ++c;
    }
    int rc = 0;
    if (lab) {
        tlbf_plot_panel p[2] = {
            {"Task response (dotted: desired)", "time (s)", "task coordinates (rad, m)", n1, s1},
            {"Control torques (actuated coordinates)", "time (s)", "generalized force (N m, N)", n2,
             s2}};
        char title[256];
        snprintf(title, sizeof title, "%s - variant %s", r->sc->name, r->vlabel);
        char *base = path_join(dir, r->vlabel, "_response");
        rc = base ? tlbf_plot_write(base, title, 2, p, 0, 0, err)
                  : tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
        free(base);
    }
    free(lab);
    free(xs);
    free(s1);
    free(s2);
    return rc;
}

/* The overlay figure (Fig. 7 layout): task rows of every variant, then the
 * named torques of every variant (variant 0 solid, 1 dashed, ...). */
int tlbf_scn_plot_figure(const tlbf_scenario *sc, scenario_run *runs,
                         const tlbf_scenario_result *res, const char *dir, tlbf_error *err)
{
    int nv = res->n_variants, k = runs[0].k, nt = sc->n_figure_torques;
    int maxs = 0;
    for (int v = 0; v < nv; ++v)
        if (res->v[v].n_samples > maxs) maxs = res->v[v].n_samples;
    if (maxs < 2) return 0;
    size_t tot = (size_t)nv * (size_t)(k + nt) * (size_t)maxs;
    double *ys = calloc(tot + 1, sizeof(double));
    tlbf_plot_series *s1 = calloc((size_t)nv * k + 1, sizeof *s1),
                     *s2 = calloc((size_t)nv * nt + 1, sizeof *s2);
    char(*lab)[128] = calloc((size_t)nv * (k + nt) + 1, sizeof *lab);
    if (!ys || !s1 || !s2 || !lab) {
        free(ys);
        free(s1);
        free(s2);
        free(lab);
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    }
    int n1 = 0, n2 = 0, li = 0;
    double *yp = ys;
    for (int i = 0; i < k; ++i)
        for (int v = 0; v < nv; ++v) {
            const tlbf_variant_result *vr = &res->v[v];
            if (i >= runs[v].k) continue;
            int keep = sc->n_figure_rows == 0;
            for (int f = 0; f < sc->n_figure_rows; ++f)
                keep |= !strcmp(sc->figure_rows[f], runs[v].row_names[i]);
            if (!keep) continue;
            for (int s = 0; s < vr->n_samples; ++s)
                yp[s] = vr->x[(size_t)s * vr->k + i];
            snprintf(lab[li], 128, "%s (%s)", runs[v].row_names[i], runs[v].vlabel);
            s1[n1++] = (tlbf_plot_series){vr->t, yp, vr->n_samples, lab[li++], i % 10, 1 + v};
            yp += maxs;
        }
    for (int j = 0; j < nt; ++j)
        for (int v = 0; v < nv; ++v) {
            const tlbf_variant_result *vr = &res->v[v];
            int c = tlbf_system_find_coordinate(runs[v].sys, sc->figure_torques[j]);
            if (c < 0) continue;
            for (int s = 0; s < vr->n_samples; ++s)
                yp[s] = vr->tau[(size_t)s * vr->n + c];
            snprintf(lab[li], 128, "tau %s (%s)", sc->figure_torques[j], runs[v].vlabel);
            s2[n2++] = (tlbf_plot_series){vr->t, yp, vr->n_samples, lab[li++], j % 10, 1 + v};
            yp += maxs;
        }
    tlbf_plot_panel p[2] = {
        {"Task response", "time (s)",
         sc->figure_task_label ? sc->figure_task_label : "task coordinates (rad, m)", n1, s1},
        {"Control torques", "time (s)", "torque (N m)", n2, s2}};
    char *base = path_join(dir, sc->figure_name ? sc->figure_name : sc->name, "");
    int rc = base ? tlbf_plot_write(base, sc->figure_title ? sc->figure_title : sc->name,
                                    nt > 0 ? 2 : 1, p, 1000, nt > 0 ? 900 : 480, err)
                  : tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    free(base);
    free(ys);
    free(s1);
    free(s2);
    free(lab);
    return rc;
}

/* ---------------------------------------------------------------- summary */

static json_t *jnum(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

/* Muscle actuation: how often and when the muscles could not realize f*,
 * and by how much; the reserves; the checks where the QP was feasible. */
static json_t *muscle_summary(const tlbf_variant_result *vr)
{
    json_t *o = json_object();
    json_object_set_new(o, "count", json_integer(vr->n_muscles));
    json_object_set_new(o, "qp_solves", json_integer(vr->qp_solves));
    json_object_set_new(o, "qp_infeasible", json_integer(vr->qp_infeasible));
    json_object_set_new(o, "reserves_used", json_integer(vr->qp_reserve_used));
    json_object_set_new(o, "unmet", json_integer(vr->qp_unmet));
    json_object_set_new(o, "first_infeasible_t", jnum(vr->first_infeasible_t));
    json_object_set_new(o, "last_infeasible_t", jnum(vr->last_infeasible_t));
    json_object_set_new(o, "max_muscle_shortfall", jnum(vr->max_infeasible_residual));
    json_object_set_new(o, "max_muscle_shortfall_t", jnum(vr->max_infeasible_residual_t));
    json_object_set_new(o, "max_reserve_force", jnum(vr->max_reserve_force));
    json_object_set_new(o, "min_activation", jnum(vr->min_activation));
    json_object_set_new(o, "max_activation", jnum(vr->max_activation));
    json_object_set_new(o, "feasible_samples", json_integer(vr->feasible_samples));
    json_object_set_new(o, "infeasible_samples", json_integer(vr->infeasible_samples));
    json_object_set_new(o, "max_task_accel_error_feasible",
                        jnum(vr->max_task_accel_error_feasible));
    json_object_set_new(o, "max_constraint_error_feasible",
                        jnum(vr->max_constraint_error_feasible));
    json_object_set_new(o, "unsolved_path_evaluations", json_integer(vr->path_unsolved));
    if (vr->path_unsolved) {
        json_object_set_new(o, "first_unsolved_path_t", jnum(vr->path_unsolved_first_t));
        json_object_set_new(o, "first_unsolved_path_muscle", json_string(vr->path_unsolved_muscle));
    }
    return o;
}

int tlbf_scn_write_summary(const tlbf_scenario *sc, const tlbf_scenario_result *res,
                           const char *dir, tlbf_error *err)
{
    json_t *root = json_object();
    json_object_set_new(root, "scenario", json_string(sc->name));
    json_object_set_new(root, "model", json_string(sc->model));
    json_t *vs = json_array();
    for (int v = 0; v < res->n_variants; ++v) {
        const tlbf_variant_result *vr = &res->v[v];
        json_t *o = json_object();
        json_object_set_new(o, "variant", json_string(vr->variant));
        json_object_set_new(o, "status",
                            json_string(vr->status ? tlbf_strerror(vr->status) : "ok"));
        if (vr->status) json_object_set_new(o, "message", json_string(vr->message));
        json_object_set_new(o, "n", json_integer(vr->n));
        json_object_set_new(o, "constraints", json_integer(vr->mc));
        json_object_set_new(o, "task_rows", json_integer(vr->k));
        json_object_set_new(o, "passive", json_integer(vr->np));
        json_object_set_new(o, "t_end", jnum(vr->t_end));
        json_object_set_new(o, "integrator_steps", json_integer(vr->steps));
        json_object_set_new(o, "dynamics_evaluations", json_integer(vr->evaluations));
        json_object_set_new(o, "control_evaluations", json_integer(vr->control_evaluations));
        json_object_set_new(o, "wall_seconds", jnum(vr->wall_seconds));
        json_object_set_new(o, "real_time_factor", jnum(vr->real_time_factor));
        json_object_set_new(o, "cpu_seconds", jnum(vr->cpu_seconds));
        json_object_set_new(o, "cpu_real_time_factor", jnum(vr->cpu_real_time_factor));
        json_object_set_new(o, "max_closed_form_error", jnum(vr->max_closed_form_error));
        json_object_set_new(o, "max_closed_form_error_orientation",
                            jnum(vr->max_closed_form_error_orientation));
        json_object_set_new(o, "max_passive_torque", jnum(vr->max_passive_torque));
        json_object_set_new(o, "max_torque", jnum(vr->max_torque));
        json_object_set_new(o, "max_constraint_error", jnum(vr->max_constraint_error));
        json_object_set_new(o, "max_lambda_mismatch", jnum(vr->max_lambda_mismatch));
        json_object_set_new(o, "max_task_accel_error", jnum(vr->max_task_accel_error));
        json_object_set_new(o, "final_task_error", jnum(vr->final_task_error));
        if (vr->n_muscles > 0) json_object_set_new(o, "muscles", muscle_summary(vr));
        json_array_append_new(vs, o);
    }
    json_object_set_new(root, "variants", vs);
    if (res->n_compare > 0 && res->n_variants > 1) {
        json_t *cmp = json_array();
        for (int v = 1; v < res->n_variants; ++v)
            for (int j = 0; j < res->n_compare; ++j) {
                json_t *o = json_object();
                json_object_set_new(o, "coordinate", json_string(sc->figure_torques[j]));
                json_object_set_new(o, "variant", json_string(res->v[v].variant));
                json_object_set_new(o, "against", json_string(res->v[0].variant));
                json_object_set_new(o, "max_abs_torque_difference",
                                    jnum(res->max_dtau[v * res->n_compare + j]));
                json_object_set_new(o, "max_abs_torque",
                                    jnum(res->max_tau[0 * res->n_compare + j]));
                json_object_set_new(o, "max_abs_torque_variant",
                                    jnum(res->max_tau[v * res->n_compare + j]));
                json_array_append_new(cmp, o);
            }
        json_object_set_new(root, "torque_comparison", cmp);
        json_t *dx = json_array();
        for (int v = 0; v < res->n_variants; ++v)
            json_array_append_new(dx, jnum(res->max_dx[v]));
        json_object_set_new(root, "max_task_difference_vs_first", dx);
    }
    char *p = path_join(dir, "summary", ".json");
    int rc = 0;
    if (!p || json_dump_file(root, p, JSON_INDENT(2) | JSON_REAL_PRECISION(10)) != 0)
        rc = tlbf_error_set(err, TLBF_EIO, "%s: cannot write the summary", p ? p : dir);
    free(p);
    json_decref(root);
    return rc;
}

int tlbf_scn_make_dir(const char *dir, tlbf_error *err)
{
    /* mkdir -p */
    char *p = tlbf_strdup(dir);
    if (!p) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    for (char *c = p + 1;; ++c) {
        if (*c == '/' || *c == 0) {
            char save = *c;
            *c = 0;
            if (mkdir(p, 0777) != 0 && errno != EEXIST) {
                int e = errno;
                tlbf_error_set(err, TLBF_EIO, "%s: cannot create the output folder (%s)", p,
                               strerror(e));
                free(p);
                return TLBF_EIO;
            }
            *c = save;
            if (!save) break;
        }
    }
    free(p);
    return 0;
}
