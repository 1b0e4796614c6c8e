/* scenario_prepare.c - one variant of a scenario made ready to run
 * (docs/control.md): its model read and compiled, the tasks, passive
 * coordinates, commanded constraint forces and initial state resolved
 * against it, and the control law evaluated once at the initial state (rank
 * of J Theta, the passive solve). Every error is found here, before any
 * variant is simulated, and names the scenario file and the variant. */
#include "scenario_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void tlbf_scn_run_free(scenario_run *r)
{
    tlbf_scn_muscles_free(r);
    tlbf_control_free(r->ctl);
    tlbf_control_buffers_free(&r->buf);
    tlbf_state_free(r->st);
    tlbf_system_free(r->sys);
    if (r->have_desc) tlbf_model_desc_free(&r->desc);
    free(r->stack.tasks);
    if (r->row_names)
        for (int i = 0; i < r->k; ++i)
            free(r->row_names[i]);
    free(r->row_names);
    free(r->pidx);
    free(r->row_task);
    free(r->kp);
    free(r->kv);
    free(r->goal);
    free(r->x0);
    free(r->e0);
    free(r->e0dot);
    free(r->xd);
    free(r->xd_dot);
    free(r->xd_ddot);
    free(r->e);
    free(r->edot);
    free(r->fstar);
    free(r->Rgoal);
    free(r->R0);
    free(r->theta);
    free(r->rot_of_task);
    free(r->q);
    free(r->u);
    free(r->q0);
    free(r->tau0);
    free(r->tau_hold);
    free(r->udot);
    free(r->lambda_fd);
    free(r->phi);
    free(r->qd);
    free(r->ud);
    free(r->Phi_check);
    free(r->task_row);
    free(r->lambda_d);
    free(r->lambda_d_set);
    memset(r, 0, sizeof *r);
}

static const char *model_name(const scenario_run *r)
{
    const tlbf_model_desc *d = tlbf_system_desc(r->sys);
    return d->name ? d->name : r->sc->model;
}

/* The stack's size and every per-run array (sized once: the per-step code
 * allocates nothing). */
static int alloc_arrays(scenario_run *r, tlbf_error *err)
{
    const tlbf_scenario *sc = r->sc;
    int k = 0, nrot = 0;
    for (int ti = 0; ti < sc->n_tasks; ++ti) {
        k += sc->tasks[ti].rows;
        nrot += sc->tasks[ti].type == TLBF_TASK_ORIENTATION;
    }
    if (nrot > TLBF_SCENARIO_MAX_ORIENTATION_TASKS)
        return tlbf_error_set(err, TLBF_EUNSUPPORTED, "%d orientation tasks (at most %d)", nrot,
                              TLBF_SCENARIO_MAX_ORIENTATION_TASKS);
    if (k > r->n - r->mc)
        return tlbf_error_set(err, TLBF_ERANK,
                              "the tasks have %d rows but the model has only %d degrees of freedom "
                              "(%d coordinates, %d constraints)",
                              k, r->n - r->mc, r->n, r->mc);
    r->k = k;
    size_t K = (size_t)k, N = (size_t)r->n, MC = (size_t)(r->mc > 0 ? r->mc : 1);
    size_t R = (size_t)nrot + 1, ND = (size_t)r->n_desc + 1;
    r->stack.tasks = calloc((size_t)sc->n_tasks, sizeof(tlbf_task));
    r->stack.n_tasks = sc->n_tasks;
    r->stack.k = k;
    r->row_task = calloc(K, sizeof(int));
    r->row_names = calloc(K, sizeof(char *));
    double **kvecs[] = {&r->kp, &r->kv,     &r->goal,    &r->x0, &r->e0,   &r->e0dot,
                        &r->xd, &r->xd_dot, &r->xd_ddot, &r->e,  &r->edot, &r->fstar};
    double **nvecs[] = {&r->q, &r->u, &r->q0, &r->tau0, &r->tau_hold, &r->udot};
    int ok = r->stack.tasks && r->row_task && r->row_names;
    for (size_t i = 0; i < sizeof kvecs / sizeof kvecs[0]; ++i)
        ok &= (*kvecs[i] = calloc(K, sizeof(double))) != NULL;
    for (size_t i = 0; i < sizeof nvecs / sizeof nvecs[0]; ++i)
        ok &= (*nvecs[i] = calloc(N, sizeof(double))) != NULL;
    r->Rgoal = calloc(9 * R, sizeof(double));
    r->R0 = calloc(9 * R, sizeof(double));
    r->theta = calloc(3 * R, sizeof(double));
    r->rot_of_task = calloc((size_t)sc->n_tasks, sizeof(int));
    r->lambda_fd = calloc(MC, sizeof(double));
    r->phi = calloc(MC, sizeof(double));
    r->qd = calloc(ND, sizeof(double));
    r->ud = calloc(ND, sizeof(double));
    r->pidx = calloc(N, sizeof(int));
    r->Phi_check = calloc(MC * N, sizeof(double));
    r->task_row = calloc(4 * K + 1, sizeof(double));
    ok &= r->Rgoal && r->R0 && r->theta && r->rot_of_task && r->lambda_fd && r->phi && r->qd &&
        r->ud && r->pidx && r->Phi_check && r->task_row;
    return ok ? 0 : tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
}

/* A coordinates task: system coordinates, range of absolute goals, row names. */
static int resolve_coordinate_task(scenario_run *r, int ti, int row, tlbf_error *err)
{
    const tlbf_scenario_task *st = &r->sc->tasks[ti];
    const tlbf_model_desc *d = tlbf_system_desc(r->sys);
    tlbf_task *tk = &r->stack.tasks[ti];
    for (int i = 0; i < st->rows; ++i) {
        const char *cn = st->coordinates[i];
        int dc = tlbf_model_find_coordinate(d, cn);
        if (dc < 0)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "tasks[%d] '%s': unknown coordinate '%s' (model '%s')", ti,
                                  st->name, cn, model_name(r));
        int sci = tlbf_system_coordinate_of_desc(r->sys, dc);
        if (sci < 0)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "tasks[%d] '%s': coordinate '%s' is locked in variant '%s' and "
                                  "cannot be a task",
                                  ti, st->name, cn, r->vlabel);
        tk->coords[i] = sci;
        const double *rg = d->coords[dc].range;
        if (!st->goal_is_offset && (st->goal[i] < rg[0] || st->goal[i] > rg[1]))
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "tasks[%d] '%s': goal %g for '%s' is outside the coordinate's "
                                  "range [%g, %g]",
                                  ti, st->name, st->goal[i], cn, rg[0], rg[1]);
        r->row_names[row + i] = tlbf_strdup(cn);
    }
    return 0;
}

/* A station or orientation task: the body, the point, row names. */
static int resolve_body_task(scenario_run *r, int ti, int row, tlbf_error *err)
{
    const tlbf_scenario_task *st = &r->sc->tasks[ti];
    const tlbf_model_desc *d = tlbf_system_desc(r->sys);
    tlbf_task *tk = &r->stack.tasks[ti];
    int b = tlbf_model_find_body(d, st->body);
    if (b < 0)
        return tlbf_error_set(err, TLBF_EINVAL, "tasks[%d] '%s': unknown body '%s' (model '%s')",
                              ti, st->name, st->body, model_name(r));
    if (b == 0)
        return tlbf_error_set(err, TLBF_EINVAL, "tasks[%d] '%s': the ground cannot be a task body",
                              ti, st->name);
    tk->body = b;
    memcpy(tk->station, st->point, sizeof tk->station);
    static const char *sfx[2][3] = {{"x", "y", "z"}, {"rx", "ry", "rz"}};
    for (int i = 0; i < 3; ++i) {
        char nm[160];
        snprintf(nm, sizeof nm, "%s_%s", st->name, sfx[st->type == TLBF_TASK_ORIENTATION][i]);
        r->row_names[row + i] = tlbf_strdup(nm);
    }
    return 0;
}

/* The scenario's tasks as a stack on this variant's system. */
static int resolve_tasks(scenario_run *r, tlbf_error *err)
{
    const tlbf_scenario *sc = r->sc;
    int row = 0, ri = 0;
    for (int ti = 0; ti < sc->n_tasks; ++ti) {
        const tlbf_scenario_task *st = &sc->tasks[ti];
        tlbf_task *tk = &r->stack.tasks[ti];
        tk->type = st->type;
        snprintf(tk->name, sizeof tk->name, "%s", st->name);
        tk->rows = st->rows;
        r->rot_of_task[ti] = st->type == TLBF_TASK_ORIENTATION ? ri++ : -1;
        int rc = st->type == TLBF_TASK_COORDINATES ? resolve_coordinate_task(r, ti, row, err)
                                                   : resolve_body_task(r, ti, row, err);
        if (rc) return rc;
        for (int i = 0; i < st->rows; ++i) {
            if (!r->row_names[row + i]) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
            r->row_task[row + i] = ti;
            r->kp[row + i] = st->kp[i];
            r->kv[row + i] = st->kv[i];
        }
        row += st->rows;
    }
    return 0;
}

/* Passive coordinates (the variant's own list if it has one); names locked
 * in this variant are skipped: there is nothing to hold. */
static int resolve_passive(scenario_run *r, tlbf_error *err)
{
    const tlbf_scenario *sc = r->sc;
    const tlbf_model_desc *d = tlbf_system_desc(r->sys);
    const char *const *pnames = (const char *const *)sc->passive;
    int pn = sc->n_passive;
    for (int i = 0; i < sc->n_passive_variant; ++i)
        if (!strcmp(sc->passive_variant_name[i], r->vlabel)) {
            pnames = (const char *const *)sc->passive_variant[i];
            pn = sc->passive_variant_count[i];
        }
    for (int i = 0; i < pn; ++i) {
        int dc = tlbf_model_find_coordinate(d, pnames[i]);
        if (dc < 0)
            return tlbf_error_set(err, TLBF_EINVAL, "passive: unknown coordinate '%s' (model '%s')",
                                  pnames[i], model_name(r));
        int sci = tlbf_system_coordinate_of_desc(r->sys, dc);
        if (sci < 0) continue;
        for (int a = 0; a < r->np; ++a)
            if (r->pidx[a] == sci)
                return tlbf_error_set(err, TLBF_EINVAL, "passive: '%s' listed twice", pnames[i]);
        r->pidx[r->np++] = sci;
    }
    return 0;
}

/* Commanded constraint forces: rows by coupling name; the others stay at
 * alpha + rho (no command: lambda_d row = the law's own multiplier, i.e.
 * nu_d = 0 there). */
static int resolve_constraint_forces(scenario_run *r, tlbf_error *err)
{
    const tlbf_scenario *sc = r->sc;
    const tlbf_model_desc *d = tlbf_system_desc(r->sys);
    if (sc->n_constraint_force == 0) return 0;
    if (r->mc == 0)
        return tlbf_error_set(err, TLBF_EINVAL, "constraint_force: variant '%s' has no constraints",
                              r->vlabel);
    if (r->np >= r->mc)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "constraint_force: variant '%s' has %d passive coordinates for %d "
                              "constraints; the passive-joint condition fixes every multiplier, so "
                              "none can be commanded (MATH 5.3)",
                              r->vlabel, r->np, r->mc);
    r->lambda_d = calloc((size_t)r->mc, sizeof(double));
    r->lambda_d_set = calloc((size_t)r->mc, sizeof(int));
    if (!r->lambda_d || !r->lambda_d_set) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    for (int i = 0; i < sc->n_constraint_force; ++i) {
        int row = -1;
        for (int j = 0; j < r->mc; ++j) {
            int cp = tlbf_system_constraint_coupling(r->sys, j);
            if (cp >= 0 && d->couplings[cp].name &&
                !strcmp(d->couplings[cp].name, sc->constraint_force[i].name))
                row = j;
        }
        if (row < 0)
            return tlbf_error_set(
                err, TLBF_EINVAL,
                "constraint_force.%s: no active coupling of that name in variant '%s'",
                sc->constraint_force[i].name, r->vlabel);
        r->lambda_d[row] = sc->constraint_force[i].value;
        r->lambda_d_set[row] = 1;
    }
    return 0;
}

/* One initial value (q or u) by coordinate name into r->q / r->u. */
static int initial_value(scenario_run *r, const tlbf_name_value *nv, int isq, tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(r->sys);
    const char *which = isq ? "q" : "u";
    int dc = tlbf_model_find_coordinate(d, nv->name);
    if (dc < 0)
        return tlbf_error_set(err, TLBF_EINVAL, "initial.%s: unknown coordinate '%s'", which,
                              nv->name);
    int sci = tlbf_system_coordinate_of_desc(r->sys, dc);
    if (sci < 0) {
        if (isq && fabs(nv->value - d->coords[dc].default_value) > 1e-12)
            return tlbf_error_set(
                err, TLBF_EINVAL,
                "initial.q.%s = %g: the coordinate is locked at %g in variant '%s'", nv->name,
                nv->value, d->coords[dc].default_value, r->vlabel);
        return 0;
    }
    if (tlbf_system_coordinate_is_dependent(r->sys, sci))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "initial.%s.%s: the coordinate is set by a coupling in variant '%s'; "
                              "give the independent coordinates only",
                              which, nv->name, r->vlabel);
    if (!isq) {
        r->u[sci] = nv->value;
        return 0;
    }
    const double *rg = d->coords[dc].range;
    if (nv->value < rg[0] || nv->value > rg[1])
        return tlbf_error_set(err, TLBF_EINVAL,
                              "initial.q.%s = %g is outside the coordinate's range [%g, %g]",
                              nv->name, nv->value, rg[0], rg[1]);
    r->q[sci] = nv->value;
    return 0;
}

/* The initial state: defaults, the scenario's values, dependents assembled. */
static int set_initial_state(scenario_run *r, tlbf_error *err)
{
    const tlbf_scenario *sc = r->sc;
    const tlbf_system *sys = r->sys;
    int rc = tlbf_state_create(sys, &r->st, err);
    if (rc) return rc;
    tlbf_state_get_q(sys, r->st, r->q);
    tlbf_state_get_u(sys, r->st, r->u);
    for (int i = 0; i < sc->n_initial_q && !rc; ++i)
        rc = initial_value(r, &sc->initial_q[i], 1, err);
    for (int i = 0; i < sc->n_initial_u && !rc; ++i)
        rc = initial_value(r, &sc->initial_u[i], 0, err);
    if (!rc) rc = tlbf_state_set_q(sys, r->st, r->q, err);
    if (!rc) rc = tlbf_state_set_u(sys, r->st, r->u, err);
    if (!rc) rc = tlbf_state_assemble(sys, r->st, err);
    if (!rc) rc = tlbf_state_set_time(sys, r->st, 0.0, err);
    if (!rc) tlbf_state_get_q(sys, r->st, r->q0);
    return rc;
}

/* Goals as absolute values from the initial task values; orientation goals
 * as rotations (R_goal, and theta, the rotation vector from R0 to it). */
static int resolve_goals(scenario_run *r, tlbf_error *err)
{
    const tlbf_scenario *sc = r->sc;
    const tlbf_model_desc *d = tlbf_system_desc(r->sys);
    int row = 0;
    for (int ti = 0; ti < sc->n_tasks; ++ti) {
        const tlbf_scenario_task *st = &sc->tasks[ti];
        for (int i = 0; i < st->rows; ++i)
            r->x0[row + i] = r->buf.x[row + i];
        if (st->type == TLBF_TASK_ORIENTATION) {
            int q = r->rot_of_task[ti];
            memcpy(r->R0 + 9 * q, r->buf.R + 9 * q, 9 * sizeof(double));
            if (st->goal_is_offset) {
                double E[9];
                tlbf_scn_rot_exp(st->goal, E);
                tlbf_mat3_mul(E, r->R0 + 9 * q, r->Rgoal + 9 * q);
            } else {
                tlbf_rotation_from_xyz(st->goal, r->Rgoal + 9 * q);
            }
            tlbf_rotation_error(r->Rgoal + 9 * q, r->R0 + 9 * q, r->theta + 3 * q);
            for (int i = 0; i < 3; ++i)
                r->goal[row + i] = NAN;
        } else {
            for (int i = 0; i < st->rows; ++i)
                r->goal[row + i] = st->goal_is_offset ? r->x0[row + i] + st->goal[i] : st->goal[i];
            for (int i = 0; st->type == TLBF_TASK_COORDINATES && st->goal_is_offset && i < st->rows;
                 ++i) {
                int dc = tlbf_system_coordinate_desc(r->sys, r->stack.tasks[ti].coords[i]);
                const double *rg = d->coords[dc].range;
                if (r->goal[row + i] < rg[0] || r->goal[row + i] > rg[1])
                    return tlbf_error_set(err, TLBF_EINVAL,
                                          "tasks[%d] '%s': goal %g for '%s' is outside the "
                                          "coordinate's range [%g, %g]",
                                          ti, st->name, r->goal[row + i], d->coords[dc].name, rg[0],
                                          rg[1]);
            }
        }
        row += st->rows;
    }
    return 0;
}

/* The control law at the initial state; the closed-form error response
 * starts from its errors; divergence bounds. */
static int initial_control(scenario_run *r, tlbf_error *err)
{
    const tlbf_scenario *sc = r->sc;
    int rc = tlbf_control_alloc(r->n, r->mc, r->k, &r->ctl, err);
    if (!rc) rc = tlbf_control_set_passive(r->ctl, r->np, r->pidx, err);
    if (!rc) rc = tlbf_control_buffers_alloc(r->sys, &r->stack, &r->buf, err);
    if (rc) return rc;
    if ((rc = tlbf_control_eval(r->sys, r->st, &r->stack, &r->buf, r->ctl, err)))
        return tlbf_error_prefix(err, "at the initial state: ");
    if ((rc = resolve_goals(r, err))) return rc;
    if ((rc = tlbf_scn_control_at(r, r->st, err)))
        return tlbf_error_prefix(err, "at the initial state: ");
    double emax = 0;
    for (int i = 0; i < r->k; ++i) {
        r->e0[i] = r->e[i];
        r->e0dot[i] = r->edot[i];
        emax = fmax(emax, fabs(r->e[i]));
    }
    r->task_bound = sc->max_task_error > 0 ? sc->max_task_error : 3 * emax + 0.05;
    double ctol = sc->integrator.constraint_tolerance > 0 ? sc->integrator.constraint_tolerance
                                                          : sc->integrator.accuracy;
    r->constraint_bound =
        sc->max_constraint_error > 0 ? sc->max_constraint_error : fmax(1e-6, 1e3 * ctol);
    r->max_passive = r->max_tau = 0;
    r->n_control = 0;
    return 0;
}

int tlbf_scn_prepare(scenario_run *r, const tlbf_scenario *sc, int vi, tlbf_error *err)
{
    memset(r, 0, sizeof *r);
    r->sc = sc;
    r->variant = sc->variants[vi];
    r->vlabel = r->variant ? r->variant : "default";
    const char *src = sc->source ? sc->source : "scenario";
    tlbf_notes notes = {0};
    int rc = tlbf_model_read(sc->model, r->variant, NULL, &r->desc, &notes, err);
    tlbf_notes_free(&notes);
    if (rc)
        return tlbf_error_prefix(err, "%s: model '%s' variant '%s': ", src, sc->model, r->vlabel);
    r->have_desc = 1;
    rc = tlbf_system_build(&r->desc, &r->sys, err);
    if (!rc) {
        r->n = tlbf_system_n(r->sys);
        r->mc = tlbf_system_nc(r->sys);
        r->n_desc = tlbf_system_desc(r->sys)->n_coords;
        rc = alloc_arrays(r, err);
    }
    if (!rc) rc = resolve_tasks(r, err);
    if (!rc) rc = resolve_passive(r, err);
    if (!rc) rc = resolve_constraint_forces(r, err);
    if (!rc) rc = set_initial_state(r, err);
    if (!rc) rc = tlbf_scn_muscles_prepare(r, err);
    if (!rc) rc = initial_control(r, err);
    if (rc) return tlbf_error_prefix(err, "%s: variant '%s': ", src, r->vlabel);
    return 0;
}
