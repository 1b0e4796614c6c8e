/* so_run.c - static optimization over a motion (docs/static-optimization.md):
 * OpenSim's AnalyzeTool + StaticOptimization steps. The motion goes through
 * tlbf_invdyn_run (the same processing, checks and forces as `tlbf invdyn`)
 * and tlbf_invdyn_kinematics (q and qdot on the same grid); every frame is
 * then solved by so_frame.c. */
#include "so_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int tlbf_so_labels(const tlbf_system *sys, const tlbf_so_options *opt, const char **labels)
{
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    int k = 0;
    for (int i = 0; i < d->n_muscles; ++i)
        labels[k++] = d->muscles[i].name;
    for (int j = 0; opt && opt->reserves && j < opt->reserves->count; ++j)
        labels[k++] = opt->reserves->items[j].name;
    return k;
}

static void append(char *buf, size_t size, const char *s)
{
    size_t len = strlen(buf);
    if (len + 8 < size) snprintf(buf + len, size - len, "%s'%s'", len ? ", " : "", s);
}

/* A coordinate missing from the motion: name it and the muscles that span
 * it (a non-zero column of L at the model's default pose). */
static int missing_coordinate(so_ws *ws, const char *mname, int j, tlbf_error *err)
{
    char spans[600] = "";
    tlbf_state *st = NULL;
    tlbf_error e2;
    tlbf_error_clear(&e2);
    if (!tlbf_state_create(ws->sys, &st, &e2) &&
        !tlbf_muscle_paths(ws->set, st, NULL, ws->L, NULL, &e2))
        for (int i = 0; i < ws->r; ++i)
            if (ws->L[i + (size_t)ws->r * j] != 0.0)
                append(spans, sizeof spans, tlbf_muscle_set_desc(ws->set, i)->name);
    if (st) tlbf_state_free(st);
    const char *cname = tlbf_system_coordinate_name(ws->sys, j);
    if (spans[0])
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: the motion has no column for coordinate '%s', which muscles "
                              "%s span: static optimization needs every coordinate of the "
                              "model",
                              mname, cname, spans);
    return tlbf_error_set(err, TLBF_EINVAL,
                          "%s: the motion has no column for coordinate '%s': static "
                          "optimization needs every coordinate of the model",
                          mname, cname);
}

typedef struct so_motion {
    tlbf_table tau;      /* inverse dynamics, one row per frame */
    tlbf_kinematics kin; /* q, qdot on the same grid */
    int *cols, *rot;
} so_motion;

static void so_motion_free(so_motion *sm)
{
    tlbf_table_free(&sm->tau);
    tlbf_kinematics_free(&sm->kin);
    free(sm->cols);
    free(sm->rot);
}

static int process_motion(so_ws *ws, const tlbf_table *motion, const char *mname, so_motion *sm,
                          tlbf_notes *notes, tlbf_error *err)
{
    const int n = ws->n;
    const tlbf_model_desc *d = tlbf_system_desc(ws->sys);
    sm->cols = calloc((size_t)n + 1, sizeof *sm->cols);
    sm->rot = calloc((size_t)n + 1, sizeof *sm->rot);
    if (!sm->cols || !sm->rot)
        return tlbf_error_set(err, TLBF_ENOMEM, "static optimization: out of memory");
    for (int j = 0; j < n; ++j) {
        const tlbf_coordinate_desc *c = &d->coords[tlbf_system_coordinate_desc(ws->sys, j)];
        sm->cols[j] = tlbf_table_find_coordinate(motion, c->name);
        sm->rot[j] = c->motion != TLBF_MOTION_TRANSLATIONAL;
        if (sm->cols[j] < 0) return missing_coordinate(ws, mname, j, err);
    }
    tlbf_invdyn_options io = {.lowpass_hz = ws->opt.lowpass_hz, .source = mname};
    int rc = tlbf_invdyn_run(ws->sys, motion, &io, &sm->tau, notes, err);
    if (!rc) rc = tlbf_invdyn_kinematics(motion, n, sm->cols, sm->rot, &io, &sm->kin, err);
    if (!rc && sm->kin.n_times != sm->tau.n_rows)
        rc = tlbf_error_set(err, TLBF_ENUMERIC, "%s: kinematics and inverse dynamics grids differ",
                            mname);
    return rc;
}

static int check_options(const tlbf_so_options *o, tlbf_error *err)
{
    if (!(o->exponent >= 1.0) || !isfinite(o->exponent))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "static optimization: the activation exponent must be a number of "
                              "at least 1, not %g",
                              o->exponent);
    if (o->exponent != 2.0 && o->solver != TLBF_QP_IPOPT)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "static optimization: activation exponent %g is not a QP: the %s "
                              "solver takes exponent 2 only; use ipopt",
                              o->exponent, tlbf_qp_solver_name(o->solver));
    if (o->solver != TLBF_QP_SPHERE && o->solver != TLBF_QP_ACTIVE_SET &&
        o->solver != TLBF_QP_IPOPT)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "static optimization: solver %s is not one of sphere, active-set, "
                              "ipopt",
                              tlbf_qp_solver_name(o->solver));
    if (!(o->t_from <= o->t_to))
        return tlbf_error_set(err, TLBF_EINVAL, "static optimization: --from %g is after --to %g",
                              o->t_from, o->t_to);
    return TLBF_OK;
}

/* AUTO resolved by the model file (fwd_opensim2_is_default), with a note
 * when physiology is on (without it both rules give F_ii = F0). */
static int resolve_rules(const tlbf_system *sys, tlbf_so_options *o, tlbf_notes *notes,
                         tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    const char *src = d->source && d->source[0] ? d->source : d->name;
    if (o->rules == TLBF_OPENSIM_AUTO) {
        char why[300];
        o->rules = fwd_opensim2_is_default(d, why, sizeof why) ? TLBF_OPENSIM_2 : TLBF_OPENSIM_4;
        if (o->physiology && notes)
            tlbf_notes_add(notes,
                           "%s: %s: static optimization's force per unit activation is "
                           "%s (--physiology %s gives %s)",
                           src, why,
                           o->rules == TLBF_OPENSIM_2
                               ? "OpenSim 2's isokinetic force (elastic tendon, passive force "
                                 "included)"
                               : "OpenSim 4's rigid-tendon active fibre force",
                           o->rules == TLBF_OPENSIM_2 ? "opensim4" : "opensim2",
                           o->rules == TLBF_OPENSIM_2 ? "OpenSim 4's" : "OpenSim 2's");
    }
    if (o->physiology && o->count_passive && o->rules == TLBF_OPENSIM_2)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "static optimization: --count-passive does not go with OpenSim 2's "
                              "physiology, whose force per unit activation already includes the "
                              "passive fibre force");
    return TLBF_OK;
}

/* The frames of the processed grid; the error (if any) names the time. */
static int run_frames(so_ws *ws, const so_motion *sm, const char *mname, tlbf_so_frame_fn on_frame,
                      void *user, tlbf_so_summary *sum, tlbf_error *err)
{
    tlbf_state *st = NULL;
    int rc = tlbf_state_create(ws->sys, &st, err);
    const int n = ws->n;
    double t_from = ws->opt.t_from;
    for (int k = 0; ws->opt.from_sample_at_or_before && k < sm->kin.n_times &&
                    sm->kin.time[k] <= ws->opt.t_from;
         ++k)
        t_from = sm->kin.time[k];
    for (int k = 0; k < sm->kin.n_times && !rc; ++k) {
        const double t = sm->kin.time[k];
        if (t < t_from || t > ws->opt.t_to) continue;
        const size_t at = (size_t)k * (size_t)n;
        tlbf_so_frame fr;
        if ((rc = tlbf_state_set_time(ws->sys, st, t, err)) ||
            (rc = tlbf_state_set_q(ws->sys, st, sm->kin.q + at, err)) ||
            (rc = tlbf_state_set_u(ws->sys, st, sm->kin.qd + at, err)) ||
            (rc = so_ws_solve(ws, st, sm->tau.data + at, &fr, err))) {
            tlbf_error_prefix(err, "%s: time %.10g: ", mname, t);
            break;
        }
        fr.index = sum->n_frames++;
        fr.time = t;
        if (ws->constrained) fr.worst_row = tlbf_muscle_set_independent(ws->set, fr.worst_row);
        if (!fr.met) sum->n_unmet++;
        if (fr.status != TLBF_QP_OPTIMAL) sum->n_not_optimal++;
        if (fr.residual > sum->worst_residual || sum->n_frames == 1) {
            sum->worst_residual = fr.residual;
            sum->worst_time = t;
            sum->worst_coordinate = fr.worst_row;
        }
        if (on_frame) rc = on_frame(user, &fr, err);
    }
    if (st) tlbf_state_free(st);
    return rc;
}

int tlbf_so_run(const tlbf_system *sys, const tlbf_table *motion, const tlbf_so_options *opt,
                tlbf_so_frame_fn on_frame, void *user, tlbf_so_summary *summary, tlbf_notes *notes,
                tlbf_error *err)
{
    tlbf_so_summary local;
    tlbf_so_summary *sum = summary ? summary : &local;
    memset(sum, 0, sizeof *sum);
    tlbf_so_options o;
    if (opt)
        o = *opt;
    else
        tlbf_so_options_default(&o);
    const char *mname = o.source ? o.source : (motion->name ? motion->name : "motion");
    int rc = check_options(&o, err);
    if (!rc) rc = resolve_rules(sys, &o, notes, err);
    if (rc) return rc;
    sum->rules = o.rules;
    so_ws ws;
    so_motion sm;
    memset(&sm, 0, sizeof sm);
    rc = so_ws_create(sys, &o, &ws, err);
    sum->n_muscles = ws.r;
    sum->n_reserves = ws.nres;
    if (!rc) rc = process_motion(&ws, motion, mname, &sm, notes, err);
    if (!rc) rc = run_frames(&ws, &sm, mname, on_frame, user, sum, err);
    if (!rc && sum->n_frames == 0)
        rc = tlbf_error_set(err, TLBF_EINVAL, "%s: no frame between --from %g and --to %g", mname,
                            o.t_from, o.t_to);
    so_motion_free(&sm);
    so_ws_free(&ws);
    return rc;
}

typedef struct table_pair {
    tlbf_table *activation, *force;
} table_pair;

static int append_rows(void *user, const tlbf_so_frame *fr, tlbf_error *err)
{
    table_pair *tp = user;
    int rc = tlbf_table_append(tp->activation, fr->time, fr->activation, err);
    return rc ? rc : tlbf_table_append(tp->force, fr->time, fr->force, err);
}

int tlbf_so_run_tables(const tlbf_system *sys, const tlbf_table *motion, const tlbf_so_options *opt,
                       tlbf_table *activation, tlbf_table *force, tlbf_so_summary *summary,
                       tlbf_notes *notes, tlbf_error *err)
{
    memset(activation, 0, sizeof *activation);
    memset(force, 0, sizeof *force);
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    int nc = d->n_muscles + (opt && opt->reserves ? opt->reserves->count : 0);
    const char **labels = calloc((size_t)nc + 1, sizeof *labels);
    if (!labels) return tlbf_error_set(err, TLBF_ENOMEM, "static optimization: out of memory");
    tlbf_so_labels(sys, opt, labels);
    int rc = tlbf_table_init(activation, "Static Optimization", nc, labels, 0, err);
    if (!rc) rc = tlbf_table_init(force, "Static Optimization", nc, labels, 0, err);
    free(labels);
    table_pair tp = {activation, force};
    if (!rc) rc = tlbf_so_run(sys, motion, opt, append_rows, &tp, summary, notes, err);
    return rc;
}
