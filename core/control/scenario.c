/* scenario.c - the closed-loop simulation driver of task-control scenarios
 * (tlbf_control.h, docs/control.md).
 *
 * Every variant is prepared and checked before any simulation starts (model,
 * names, ranges, the rank of J Theta and the passive-joint solve at the
 * initial state). Then, per variant, the bridge integrates with the control
 * law as its force callback: at every dynamics evaluation, or at a fixed
 * control rate with the torque held between ticks (the integration is then
 * split at the ticks so the hold is exact). At every output sample the
 * driver records q, u, the task, the torque and the physical multipliers
 * (from forward dynamics with that torque), and checks the closed-form error
 * response, S_p tau, the constraint errors and divergence. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_control.h"

#include "tlbf_io.h"
#include "tlbf_dynamics.h"

#include <cblas.h>
#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#define IDX(i, j, ld) ((size_t)(i) + (size_t)(j) * (size_t)(ld))

double tlbf_second_order_response(double kp, double kv, double e0, double e0dot, double t)
{
    double disc = kv * kv - 4 * kp;
    double scale = fmax(kv * kv, 4 * kp);
    if (fabs(disc) <= 1e-12 * scale) {          /* critically damped (also kp = kv = 0) */
        double w = 0.5 * kv;
        return (e0 + (e0dot + w * e0) * t) * exp(-w * t);
    }
    if (disc > 0) {                              /* over-damped */
        double sq = sqrt(disc);
        double r1 = 0.5 * (-kv + sq), r2 = 0.5 * (-kv - sq);
        double A = (e0dot - r2 * e0) / (r1 - r2);
        return A * exp(r1 * t) + (e0 - A) * exp(r2 * t);
    }
    double s = -0.5 * kv, w = 0.5 * sqrt(-disc);  /* under-damped */
    return exp(s * t) * (e0 * cos(w * t) + (e0dot - s * e0) / w * sin(w * t));
}

/* Rodrigues: R = exp([v]x) */
static void rot_exp(const double v[3], double R[9])
{
    double th = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    double a = th < 1e-8 ? 1 - th * th / 6 : sin(th) / th;
    double b = th < 1e-8 ? 0.5 - th * th / 24 : (1 - cos(th)) / (th * th);
    double K[9] = {0, v[2], -v[1], -v[2], 0, v[0], v[1], -v[0], 0}; /* column-major [v]x */
    double K2[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double s = 0;
            for (int l = 0; l < 3; ++l) s += K[i + 3 * l] * K[l + 3 * j];
            K2[i + 3 * j] = s;
        }
    for (int i = 0; i < 9; ++i) R[i] = a * K[i] + b * K2[i];
    R[0] += 1; R[4] += 1; R[8] += 1;
}

static void mat3_mul(const double A[9], const double B[9], double C[9])
{
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double s = 0;
            for (int l = 0; l < 3; ++l) s += A[i + 3 * l] * B[l + 3 * j];
            C[i + 3 * j] = s;
        }
}

/* ------------------------------------------------------------------ a run */

typedef struct run {
    const tlbf_scenario *sc;
    const char *variant;
    const char *vlabel;         /* variant name for files and messages */
    tlbf_model_desc desc;
    int have_desc;
    tlbf_system *sys;
    tlbf_state *st;
    tlbf_task_stack stack;
    tlbf_control *ctl;
    tlbf_control_buffers buf;
    int n, mc, k, np, n_desc;
    int *pidx;
    int *row_task;              /* k: task of each row */
    char **row_names;           /* k */
    double *kp, *kv, *goal, *x0, *e0, *e0dot;
    double *xd, *xd_dot, *xd_ddot, *e, *edot, *fstar;
    double *Rgoal, *R0, *theta; /* 9 / 9 / 3 per orientation task (task order) */
    int *rot_of_task;           /* n_tasks: index among orientation tasks, -1 */
    double *q, *u, *q0, *tau0, *tau_hold, *udot, *lambda_fd, *phi, *qd, *ud, *Phi_check;
    double *lambda_d;           /* mc, commanded multipliers, or NULL */
    int *lambda_d_set;          /* mc: 1 where commanded */
    int zoh;
    double max_passive, max_tau;
    long n_control;
    int cb_rc;
    tlbf_error cb_err;
    double task_bound, constraint_bound;
} run;

static void run_free(run *r)
{
    tlbf_control_free(r->ctl);
    tlbf_control_buffers_free(&r->buf);
    tlbf_state_free(r->st);
    tlbf_system_free(r->sys);
    if (r->have_desc) tlbf_model_desc_free(&r->desc);
    free(r->stack.tasks);
    if (r->row_names)
        for (int i = 0; i < r->k; ++i) free(r->row_names[i]);
    free(r->row_names);
    free(r->pidx); free(r->row_task);
    free(r->kp); free(r->kv); free(r->goal); free(r->x0); free(r->e0); free(r->e0dot);
    free(r->xd); free(r->xd_dot); free(r->xd_ddot); free(r->e); free(r->edot); free(r->fstar);
    free(r->Rgoal); free(r->R0); free(r->theta); free(r->rot_of_task);
    free(r->q); free(r->u); free(r->q0); free(r->tau0); free(r->tau_hold); free(r->udot);
    free(r->lambda_fd); free(r->phi); free(r->qd); free(r->ud); free(r->Phi_check); free(r->lambda_d); free(r->lambda_d_set);
    memset(r, 0, sizeof *r);
}

/* Desired values at time t (rows), and for orientation tasks R_d. */
static void desired(run *r, double t, double *Rd_all)
{
    const tlbf_scenario *sc = r->sc;
    int row = 0;
    for (int ti = 0; ti < sc->n_tasks; ++ti) {
        const tlbf_scenario_task *tk = &sc->tasks[ti];
        double s = 1, sd = 0, sdd = 0;
        if (tk->trajectory == TLBF_TRAJ_MIN_JERK) {
            double T = tk->trajectory_duration, a = t / T;
            if (a < 1) {
                s = a * a * a * (10 - 15 * a + 6 * a * a);
                sd = 30 * a * a * (1 - a) * (1 - a) / T;
                sdd = 60 * a * (1 - 3 * a + 2 * a * a) / (T * T);
            }
        }
        if (tk->type == TLBF_TASK_ORIENTATION) {
            int ri = r->rot_of_task[ti];
            const double *th = r->theta + 3 * ri;
            double v[3] = {s * th[0], s * th[1], s * th[2]}, E[9];
            rot_exp(v, E);
            mat3_mul(E, r->R0 + 9 * ri, Rd_all + 9 * ri);
            for (int i = 0; i < 3; ++i) {
                r->xd[row + i] = NAN;   /* filled with the desired angles below */
                r->xd_dot[row + i] = sd * th[i];
                r->xd_ddot[row + i] = sdd * th[i];
            }
            tlbf_rotation_to_xyz(Rd_all + 9 * ri, r->xd + row);
        } else {
            for (int i = 0; i < tk->rows; ++i) {
                double d = r->goal[row + i] - r->x0[row + i];
                r->xd[row + i] = r->x0[row + i] + s * d;
                r->xd_dot[row + i] = sd * d;
                r->xd_ddot[row + i] = sdd * d;
            }
        }
        row += tk->rows;
    }
}

/* The control law on state st (tlbf_control_eval, errors, f*, tau0, law). */
static int control_at(run *r, tlbf_state *st, tlbf_error *err)
{
    const tlbf_system *sys = r->sys;
    int rc = tlbf_control_eval(sys, st, &r->stack, &r->buf, r->ctl, err);
    if (rc) return rc;
    double t = tlbf_state_get_time(sys, st);
    double Rd[9 * 8];
    desired(r, t, Rd);
    int row = 0;
    for (int ti = 0; ti < r->sc->n_tasks; ++ti) {
        const tlbf_scenario_task *tk = &r->sc->tasks[ti];
        if (tk->type == TLBF_TASK_ORIENTATION) {
            int ri = r->rot_of_task[ti];
            tlbf_rotation_error(Rd + 9 * ri, r->buf.R + 9 * ri, r->e + row);
        } else {
            for (int i = 0; i < tk->rows; ++i) r->e[row + i] = r->xd[row + i] - r->buf.x[row + i];
        }
        for (int i = 0; i < tk->rows; ++i) r->edot[row + i] = r->xd_dot[row + i] - r->buf.xdot[row + i];
        row += tk->rows;
    }
    tlbf_control_fstar(r->k, r->kp, r->kv, r->e, r->edot, r->xd_ddot, r->fstar);
    const double *tau0 = NULL;
    if (r->sc->posture_kp > 0 || r->sc->posture_kv > 0) {
        tlbf_state_get_q(sys, st, r->q);
        tlbf_state_get_u(sys, st, r->u);
        /* a joint-space acceleration, mass-weighted: tau0 = M (-kp (q - q0) - kv u), so every
         * null-space mode sees the same stiffness per inertia (raw joint gains on the
         * 1e-4 kg m^2 hand make the null-space dynamics stiff and unstable) */
        for (int i = 0; i < r->n; ++i)
            r->udot[i] = -r->sc->posture_kp * (r->q[i] - r->q0[i]) - r->sc->posture_kv * r->u[i];
        cblas_dsymv(CblasColMajor, CblasLower, r->n, 1.0, r->buf.M, r->n, r->udot, 1, 0.0, r->tau0, 1);
        tau0 = r->tau0;
    }
    if (r->lambda_d)  /* rows without a command: nu_d = 0 there */
        for (int j = 0; j < r->mc; ++j)
            if (!r->lambda_d_set[j]) r->lambda_d[j] = r->ctl->alpha[j] + r->ctl->rho[j];
    rc = tlbf_control_law(r->ctl, r->fstar, tau0, r->lambda_d, NULL, NULL, err);
    if (rc) return rc;
    r->n_control++;
    const double *tau = r->ctl->tau;
    for (int i = 0; i < r->n; ++i) if (fabs(tau[i]) > r->max_tau) r->max_tau = fabs(tau[i]);
    for (int a = 0; a < r->np; ++a)
        if (fabs(tau[r->pidx[a]]) > r->max_passive) r->max_passive = fabs(tau[r->pidx[a]]);
    return 0;
}

static int force_cb(void *user, const tlbf_system *sys, tlbf_state *view, double *tau)
{
    run *r = user;
    (void)sys;
    if (r->zoh) {
        memcpy(tau, r->tau_hold, (size_t)r->n * sizeof(double));
        return 0;
    }
    int rc = control_at(r, view, &r->cb_err);
    if (rc) {
        r->cb_rc = rc;
        return rc;
    }
    memcpy(tau, r->ctl->tau, (size_t)r->n * sizeof(double));
    return 0;
}

static int find_desc_coord(const tlbf_model_desc *d, const char *name)
{
    return tlbf_model_find_coordinate(d, name);
}

/* Build the variant's system and resolve and check everything in the scenario. */
static int prepare(run *r, const tlbf_scenario *sc, int vi, tlbf_error *err)
{
    memset(r, 0, sizeof *r);
    r->sc = sc;
    r->variant = sc->variants[vi];
    r->vlabel = r->variant ? r->variant : "default";
    const char *src = sc->source ? sc->source : "scenario";
    tlbf_notes notes = {0};
    int rc = tlbf_model_read(sc->model, r->variant, NULL, &r->desc, &notes, err);
    tlbf_notes_free(&notes);
    if (rc) return tlbf_error_prefix(err, "%s: model '%s' variant '%s': ", src, sc->model, r->vlabel);
    r->have_desc = 1;
    if ((rc = tlbf_system_build(&r->desc, &r->sys, err)))
        return tlbf_error_prefix(err, "%s: variant '%s': ", src, r->vlabel);
    const tlbf_system *sys = r->sys;
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    r->n = tlbf_system_n(sys);
    r->mc = tlbf_system_nc(sys);
    r->n_desc = d->n_coords;
    int n = r->n;

    /* tasks -> stack */
    int k = 0, nrot = 0;
    for (int ti = 0; ti < sc->n_tasks; ++ti) {
        k += sc->tasks[ti].rows;
        nrot += sc->tasks[ti].type == TLBF_TASK_ORIENTATION;
    }
    if (nrot > 8)
        return tlbf_error_set(err, TLBF_EUNSUPPORTED, "%s: at most 8 orientation tasks", src);
    if (k > n - r->mc)
        return tlbf_error_set(err, TLBF_ERANK,
                              "%s: variant '%s': the tasks have %d rows but the model has only %d "
                              "degrees of freedom (%d coordinates, %d constraints)", src, r->vlabel,
                              k, n - r->mc, n, r->mc);
    r->k = k;
    size_t K = (size_t)k, N = (size_t)n, MC = (size_t)(r->mc > 0 ? r->mc : 1);
    r->stack.tasks = calloc((size_t)sc->n_tasks, sizeof(tlbf_task));
    r->stack.n_tasks = sc->n_tasks;
    r->stack.k = k;
    r->row_task = calloc(K, sizeof(int));
    r->row_names = calloc(K, sizeof(char *));
    r->kp = calloc(K, sizeof(double)); r->kv = calloc(K, sizeof(double));
    r->goal = calloc(K, sizeof(double)); r->x0 = calloc(K, sizeof(double));
    r->e0 = calloc(K, sizeof(double)); r->e0dot = calloc(K, sizeof(double));
    r->xd = calloc(K, sizeof(double)); r->xd_dot = calloc(K, sizeof(double));
    r->xd_ddot = calloc(K, sizeof(double)); r->e = calloc(K, sizeof(double));
    r->edot = calloc(K, sizeof(double)); r->fstar = calloc(K, sizeof(double));
    r->Rgoal = calloc(9 * (size_t)(nrot + 1), sizeof(double));
    r->R0 = calloc(9 * (size_t)(nrot + 1), sizeof(double));
    r->theta = calloc(3 * (size_t)(nrot + 1), sizeof(double));
    r->rot_of_task = calloc((size_t)sc->n_tasks, sizeof(int));
    r->q = calloc(N, sizeof(double)); r->u = calloc(N, sizeof(double));
    r->q0 = calloc(N, sizeof(double)); r->tau0 = calloc(N, sizeof(double));
    r->tau_hold = calloc(N, sizeof(double)); r->udot = calloc(N, sizeof(double));
    r->lambda_fd = calloc(MC, sizeof(double)); r->phi = calloc(MC, sizeof(double));
    r->qd = calloc((size_t)d->n_coords + 1, sizeof(double));
    r->ud = calloc((size_t)d->n_coords + 1, sizeof(double));
    r->pidx = calloc(N, sizeof(int));
    r->Phi_check = calloc(MC * N, sizeof(double));
    if (!r->Phi_check ||!r->stack.tasks || !r->row_task || !r->row_names || !r->kp || !r->kv || !r->goal ||
        !r->x0 || !r->e0 || !r->e0dot || !r->xd || !r->xd_dot || !r->xd_ddot || !r->e ||
        !r->edot || !r->fstar || !r->Rgoal || !r->R0 || !r->theta || !r->rot_of_task || !r->q ||
        !r->u || !r->q0 || !r->tau0 || !r->tau_hold || !r->udot || !r->lambda_fd || !r->phi ||
        !r->qd || !r->ud || !r->pidx)
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    int row = 0, ri = 0;
    for (int ti = 0; ti < sc->n_tasks; ++ti) {
        const tlbf_scenario_task *st = &sc->tasks[ti];
        tlbf_task *tk = &r->stack.tasks[ti];
        tk->type = st->type;
        snprintf(tk->name, sizeof tk->name, "%s", st->name);
        tk->rows = st->rows;
        r->rot_of_task[ti] = -1;
        if (st->type == TLBF_TASK_COORDINATES) {
            for (int i = 0; i < st->rows; ++i) {
                const char *cn = st->coordinates[i];
                int dc = find_desc_coord(d, cn);
                if (dc < 0)
                    return tlbf_error_set(err, TLBF_EINVAL,
                                          "%s: tasks[%d] '%s': unknown coordinate '%s' (model '%s')",
                                          src, ti, st->name, cn, d->name ? d->name : sc->model);
                int sci = tlbf_system_coordinate_of_desc(sys, dc);
                if (sci < 0)
                    return tlbf_error_set(err, TLBF_EINVAL,
                                          "%s: tasks[%d] '%s': coordinate '%s' is locked in variant "
                                          "'%s' and cannot be a task", src, ti, st->name, cn, r->vlabel);
                tk->coords[i] = sci;
                const double *rg = d->coords[dc].range;
                if (!st->goal_is_offset && (st->goal[i] < rg[0] || st->goal[i] > rg[1]))
                    return tlbf_error_set(err, TLBF_EINVAL,
                                          "%s: tasks[%d] '%s': goal %g for '%s' is outside the "
                                          "coordinate's range [%g, %g]", src, ti, st->name,
                                          st->goal[i], cn, rg[0], rg[1]);
                size_t len = strlen(cn) + 1;
                r->row_names[row + i] = malloc(len);
                if (r->row_names[row + i]) memcpy(r->row_names[row + i], cn, len);
            }
        } else {
            int b = tlbf_model_find_body(d, st->body);
            if (b < 0)
                return tlbf_error_set(err, TLBF_EINVAL, "%s: tasks[%d] '%s': unknown body '%s' (model '%s')",
                                      src, ti, st->name, st->body, d->name ? d->name : sc->model);
            if (b == 0)
                return tlbf_error_set(err, TLBF_EINVAL, "%s: tasks[%d] '%s': the ground cannot be a task body",
                                      src, ti, st->name);
            tk->body = b;
            memcpy(tk->station, st->point, sizeof tk->station);
            static const char *sfx[2][3] = {{"x", "y", "z"}, {"rx", "ry", "rz"}};
            for (int i = 0; i < 3; ++i) {
                char nm[160];
                snprintf(nm, sizeof nm, "%s_%s", st->name, sfx[st->type == TLBF_TASK_ORIENTATION][i]);
                size_t len = strlen(nm) + 1;
                r->row_names[row + i] = malloc(len);
                if (r->row_names[row + i]) memcpy(r->row_names[row + i], nm, len);
            }
            if (st->type == TLBF_TASK_ORIENTATION) r->rot_of_task[ti] = ri++;
        }
        for (int i = 0; i < st->rows; ++i) {
            if (!r->row_names[row + i]) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
            r->row_task[row + i] = ti;
            r->kp[row + i] = st->kp[i];
            r->kv[row + i] = st->kv[i];
        }
        row += st->rows;
    }

    /* passive coordinates */
    const char *const *pnames = (const char *const *)sc->passive;
    int pn = sc->n_passive;
    for (int i = 0; i < sc->n_passive_variant; ++i)
        if (!strcmp(sc->passive_variant_name[i], r->vlabel)) {
            pnames = (const char *const *)sc->passive_variant[i];
            pn = sc->passive_variant_count[i];
        }
    for (int i = 0; i < pn; ++i) {
        int dc = find_desc_coord(d, pnames[i]);
        if (dc < 0)
            return tlbf_error_set(err, TLBF_EINVAL, "%s: passive: unknown coordinate '%s' (model '%s')",
                                  src, pnames[i], d->name ? d->name : sc->model);
        int sci = tlbf_system_coordinate_of_desc(sys, dc);
        if (sci < 0) continue;  /* locked in this variant: nothing to hold */
        for (int a = 0; a < r->np; ++a)
            if (r->pidx[a] == sci)
                return tlbf_error_set(err, TLBF_EINVAL, "%s: passive: '%s' listed twice", src, pnames[i]);
        r->pidx[r->np++] = sci;
    }
    /* commanded constraint forces: rows by coupling name; the others stay at alpha + rho
     * (no command: lambda_d row = the law's own multiplier, i.e. nu_d = 0 there) */
    if (sc->n_constraint_force > 0) {
        if (r->mc == 0)
            return tlbf_error_set(err, TLBF_EINVAL, "%s: constraint_force: variant '%s' has no constraints",
                                  src, r->vlabel);
        if (r->np >= r->mc)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "%s: constraint_force: variant '%s' has %d passive coordinates for %d "
                                  "constraints; the passive-joint condition fixes every multiplier, so "
                                  "none can be commanded (MATH 5.3)", src, r->vlabel, r->np, r->mc);
        r->lambda_d = calloc(MC, sizeof(double));
        r->lambda_d_set = calloc(MC, sizeof(int));
        if (!r->lambda_d || !r->lambda_d_set) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
        for (int i = 0; i < sc->n_constraint_force; ++i) {
            int row = -1;
            for (int j = 0; j < r->mc; ++j) {
                int cp = tlbf_system_constraint_coupling(sys, j);
                if (cp >= 0 && d->couplings[cp].name && !strcmp(d->couplings[cp].name, sc->constraint_force[i].name))
                    row = j;
            }
            if (row < 0)
                return tlbf_error_set(err, TLBF_EINVAL,
                                      "%s: constraint_force.%s: no active coupling of that name in variant '%s'",
                                      src, sc->constraint_force[i].name, r->vlabel);
            r->lambda_d[row] = sc->constraint_force[i].value;
            r->lambda_d_set[row] = 1;
        }
    }

    /* initial state */
    if ((rc = tlbf_state_create(sys, &r->st, err))) return rc;
    tlbf_state_get_q(sys, r->st, r->q);
    tlbf_state_get_u(sys, r->st, r->u);
    for (int i = 0; i < sc->n_initial_q + sc->n_initial_u; ++i) {
        int isq = i < sc->n_initial_q;
        const tlbf_name_value *nv = isq ? &sc->initial_q[i] : &sc->initial_u[i - sc->n_initial_q];
        int dc = find_desc_coord(d, nv->name);
        if (dc < 0)
            return tlbf_error_set(err, TLBF_EINVAL, "%s: initial.%s: unknown coordinate '%s'", src,
                                  isq ? "q" : "u", nv->name);
        int sci = tlbf_system_coordinate_of_desc(sys, dc);
        if (sci < 0) {
            if (isq && fabs(nv->value - d->coords[dc].default_value) > 1e-12)
                return tlbf_error_set(err, TLBF_EINVAL,
                                      "%s: initial.q.%s = %g: the coordinate is locked at %g in "
                                      "variant '%s'", src, nv->name, nv->value,
                                      d->coords[dc].default_value, r->vlabel);
            continue;
        }
        if (tlbf_system_coordinate_is_dependent(sys, sci))
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "%s: initial.%s.%s: the coordinate is set by a coupling in variant "
                                  "'%s'; give the independent coordinates only", src, isq ? "q" : "u",
                                  nv->name, r->vlabel);
        if (isq) {
            const double *rg = d->coords[dc].range;
            if (nv->value < rg[0] || nv->value > rg[1])
                return tlbf_error_set(err, TLBF_EINVAL,
                                      "%s: initial.q.%s = %g is outside the coordinate's range [%g, %g]",
                                      src, nv->name, nv->value, rg[0], rg[1]);
            r->q[sci] = nv->value;
        } else {
            r->u[sci] = nv->value;
        }
    }
    if ((rc = tlbf_state_set_q(sys, r->st, r->q, err))) return rc;
    if ((rc = tlbf_state_set_u(sys, r->st, r->u, err))) return rc;
    if ((rc = tlbf_state_assemble(sys, r->st, err))) return rc;
    if ((rc = tlbf_state_set_time(sys, r->st, 0.0, err))) return rc;
    tlbf_state_get_q(sys, r->st, r->q0);

    /* control workspace and the initial evaluation: rank of J Theta, passive solve */
    if ((rc = tlbf_control_alloc(n, r->mc, k, &r->ctl, err))) return rc;
    if ((rc = tlbf_control_set_passive(r->ctl, r->np, r->pidx, err))) return rc;
    if ((rc = tlbf_control_buffers_alloc(sys, &r->stack, &r->buf, err))) return rc;
    if ((rc = tlbf_control_eval(sys, r->st, &r->stack, &r->buf, r->ctl, err)))
        return tlbf_error_prefix(err, "%s: variant '%s' at the initial state: ", src, r->vlabel);
    /* goals: absolute values; orientation goals as rotations */
    row = 0;
    for (int ti = 0; ti < sc->n_tasks; ++ti) {
        const tlbf_scenario_task *st = &sc->tasks[ti];
        for (int i = 0; i < st->rows; ++i) r->x0[row + i] = r->buf.x[row + i];
        if (st->type == TLBF_TASK_ORIENTATION) {
            int q = r->rot_of_task[ti];
            memcpy(r->R0 + 9 * q, r->buf.R + 9 * q, 9 * sizeof(double));
            if (st->goal_is_offset) {
                double E[9];
                rot_exp(st->goal, E);
                mat3_mul(E, r->R0 + 9 * q, r->Rgoal + 9 * q);
            } else {
                tlbf_rotation_from_xyz(st->goal, r->Rgoal + 9 * q);
            }
            tlbf_rotation_error(r->Rgoal + 9 * q, r->R0 + 9 * q, r->theta + 3 * q);
            for (int i = 0; i < 3; ++i) r->goal[row + i] = NAN;
        } else {
            for (int i = 0; i < st->rows; ++i)
                r->goal[row + i] = st->goal_is_offset ? r->x0[row + i] + st->goal[i] : st->goal[i];
            if (st->type == TLBF_TASK_COORDINATES && st->goal_is_offset)
                for (int i = 0; i < st->rows; ++i) {
                    int dc = tlbf_system_coordinate_desc(sys, r->stack.tasks[ti].coords[i]);
                    const double *rg = d->coords[dc].range;
                    if (r->goal[row + i] < rg[0] || r->goal[row + i] > rg[1])
                        return tlbf_error_set(err, TLBF_EINVAL,
                                              "%s: tasks[%d] '%s': goal %g for '%s' is outside the "
                                              "coordinate's range [%g, %g]", src, ti, st->name,
                                              r->goal[row + i], d->coords[dc].name, rg[0], rg[1]);
                }
        }
        row += st->rows;
    }
    if ((rc = control_at(r, r->st, err)))
        return tlbf_error_prefix(err, "%s: variant '%s' at the initial state: ", src, r->vlabel);
    double emax = 0;
    for (int i = 0; i < k; ++i) {
        r->e0[i] = r->e[i];
        r->e0dot[i] = r->edot[i];
        emax = fmax(emax, fabs(r->e[i]));
    }
    r->task_bound = sc->max_task_error > 0 ? sc->max_task_error : 3 * emax + 0.05;
    double ctol = sc->integrator.constraint_tolerance > 0 ? sc->integrator.constraint_tolerance
                                                          : sc->integrator.accuracy;
    r->constraint_bound = sc->max_constraint_error > 0 ? sc->max_constraint_error : fmax(1e-6, 1e3 * ctol);
    r->max_passive = r->max_tau = 0;
    r->n_control = 0;
    return 0;
}

/* ---------------------------------------------------------------- outputs */

typedef struct writers {
    int open;
    tlbf_sto_writer q, u, task, tau, lambda, checks;
    int have_lambda;
} writers;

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
    for (int i = 0; i < n; ++i) free(l[i]);
    free(l);
}

static int writers_open(writers *w, run *r, const char *dir, tlbf_error *err)
{
    memset(w, 0, sizeof *w);
    const tlbf_model_desc *d = tlbf_system_desc(r->sys);
    int nd = d->n_coords, n = r->n, k = r->k, mc = r->mc;
    char **dnames = calloc((size_t)nd + 1, sizeof(char *));
    char **snames = calloc((size_t)n + 1, sizeof(char *));
    char **cnames = calloc((size_t)mc + 1, sizeof(char *));
    if (!dnames || !snames || !cnames) {
        free(dnames); free(snames); free(cnames);
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    }
    for (int i = 0; i < nd; ++i) dnames[i] = d->coords[i].name;
    for (int i = 0; i < n; ++i) snames[i] = (char *)tlbf_system_coordinate_name(r->sys, i);
    char rowbuf[32];
    for (int j = 0; j < mc; ++j) {
        int c = tlbf_system_constraint_coupling(r->sys, j);
        cnames[j] = c >= 0 && d->couplings[c].name ? d->couplings[c].name : NULL;
        if (!cnames[j]) { snprintf(rowbuf, sizeof rowbuf, "constraint%d", j); cnames[j] = rowbuf; }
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
    if (!rc) rc = lt ? open_writer(&w->task, dir, r->vlabel, "task", name, 4 * k, lt, err)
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
    free(dnames); free(snames); free(cnames);
    w->open = 1;
    return rc;
}

static void writers_close(writers *w)
{
    if (!w->open) return;
    tlbf_error e = {0};
    if (w->q.f) tlbf_sto_writer_close(&w->q, &e);
    if (w->u.f) tlbf_sto_writer_close(&w->u, &e);
    if (w->task.f) tlbf_sto_writer_close(&w->task, &e);
    if (w->tau.f) tlbf_sto_writer_close(&w->tau, &e);
    if (w->have_lambda && w->lambda.f) tlbf_sto_writer_close(&w->lambda, &e);
    if (w->checks.f) tlbf_sto_writer_close(&w->checks, &e);
    w->open = 0;
}

/* ---------------------------------------------------------------- samples */

static int grow(double **a, size_t n)
{
    double *p = realloc(*a, n * sizeof(double));
    if (!p) return -1;
    *a = p;
    return 0;
}

/* Record one output sample at the state's time; checks and divergence. */
static int sample(run *r, tlbf_variant_result *vr, writers *w, int *cap, int last, tlbf_error *err)
{
    const tlbf_system *sys = r->sys;
    tlbf_state *st = r->st;
    double t = tlbf_state_get_time(sys, st);
    int n = r->n, k = r->k, mc = r->mc;
    tlbf_state_get_q(sys, st, r->q);
    tlbf_state_get_u(sys, st, r->u);
    if (!tlbf_all_finite(r->q, (size_t)n) || !tlbf_all_finite(r->u, (size_t)n))
        return tlbf_error_set(err, TLBF_EDIVERGED, "the state became non-finite at t = %.6g s", t);
    /* the control quantities at this state (x, e, f*); in hold mode tau is the held one */
    long saved = r->n_control;
    double mp = r->max_passive, mt = r->max_tau;
    int rc = control_at(r, st, err);
    if (rc) return tlbf_error_prefix(err, "at t = %.6g s: ", t);
    if (r->zoh) { r->n_control = saved; r->max_passive = mp; r->max_tau = mt; }
    const double *tau = r->zoh ? r->tau_hold : r->ctl->tau;
    /* The independent checks (forward dynamics with this torque: its multipliers and task
     * acceleration; a fresh Phi) at every 5th sample, the last, and every sample under a
     * hold (where the law's own lambda is not the physical one). Between them the written
     * multipliers are the law's lambda = alpha + rho - nu, which the checks confirm. */
    int full = r->zoh || last || vr->n_samples % 5 == 0;
    if (full) {
        rc = tlbf_forward_dynamics(sys, st, tau, r->udot, r->lambda_fd, err);
        if (rc) return tlbf_error_prefix(err, "at t = %.6g s: ", t);
    } else if (mc > 0) {
        memcpy(r->lambda_fd, r->ctl->lambda, (size_t)mc * sizeof(double));
    }
    double cerr = 0;
    if (mc > 0) {
        if ((rc = tlbf_constraint_errors(sys, st, r->phi, err))) return rc;
        for (int j = 0; j < mc; ++j) cerr = fmax(cerr, fabs(r->phi[j]));
        if (r->buf.phi_constant && full) {
            /* the controller reuses Phi (linear couplings): confirm it against a fresh query
             * (the query costs as much as a control evaluation) */
            if ((rc = tlbf_constraint_jacobian(sys, st, r->Phi_check, err))) return rc;
            if ((rc = tlbf_constraint_bias(sys, st, r->phi, err))) return rc;
            double dmax = 0;
            for (size_t i = 0; i < (size_t)mc * (size_t)n; ++i)
                dmax = fmax(dmax, fabs(r->Phi_check[i] - r->buf.Phi[i]));
            for (int j = 0; j < mc; ++j) dmax = fmax(dmax, fabs(r->phi[j]));
            if (dmax > 1e-12)
                return tlbf_error_set(err, TLBF_ENUMERIC,
                                      "at t = %.6g s: the constraint Jacobian changed by %.3g although "
                                      "every coupling is linear (or Phidot u is not zero)", t, dmax);
        }
    }
    double lmis = 0, amis = 0;
    if (!r->zoh && full) {
        for (int j = 0; j < mc; ++j) lmis = fmax(lmis, fabs(r->lambda_fd[j] - r->ctl->lambda[j]));
        for (int i = 0; i < k; ++i) {
            double a = r->buf.Jdot_u[i];
            for (int j = 0; j < n; ++j) a += r->buf.J[IDX(i, j, k)] * r->udot[j];
            amis = fmax(amis, fabs(a - r->fstar[i]));
        }
    }
    double cf = 0, cfo = 0, emax = 0;
    double *trow = calloc(4 * (size_t)k + 1, sizeof(double));
    if (!trow) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    for (int i = 0; i < k; ++i) {
        double ecf = tlbf_second_order_response(r->kp[i], r->kv[i], r->e0[i], r->e0dot[i], t);
        double dev = r->e[i] - ecf;
        if (r->stack.tasks[r->row_task[i]].type == TLBF_TASK_ORIENTATION) cfo = fmax(cfo, fabs(dev));
        else cf = fmax(cf, fabs(dev));
        emax = fmax(emax, fabs(r->e[i]));
        trow[4 * i] = r->buf.x[i];
        trow[4 * i + 1] = r->xd[i];
        trow[4 * i + 2] = r->e[i];
        trow[4 * i + 3] = dev;
    }
    double sp = 0;
    for (int a = 0; a < r->np; ++a) sp = fmax(sp, fabs(tau[r->pidx[a]]));
    vr->max_closed_form_error = fmax(vr->max_closed_form_error, cf);
    vr->max_closed_form_error_orientation = fmax(vr->max_closed_form_error_orientation, cfo);
    vr->max_constraint_error = fmax(vr->max_constraint_error, cerr);
    vr->max_lambda_mismatch = fmax(vr->max_lambda_mismatch, lmis);
    vr->max_task_accel_error = fmax(vr->max_task_accel_error, amis);
    vr->final_task_error = emax;
    vr->t_end = t;
    /* series */
    if (vr->n_samples >= *cap) {
        int nc = *cap ? 2 * *cap : 256;
        if (grow(&vr->t, (size_t)nc) || grow(&vr->x, (size_t)nc * k) || grow(&vr->xd, (size_t)nc * k) ||
            grow(&vr->tau, (size_t)nc * n)) {
            free(trow);
            return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
        }
        *cap = nc;
    }
    int s = vr->n_samples++;
    vr->t[s] = t;
    memcpy(vr->x + (size_t)s * k, r->buf.x, (size_t)k * sizeof(double));
    memcpy(vr->xd + (size_t)s * k, r->xd, (size_t)k * sizeof(double));
    memcpy(vr->tau + (size_t)s * n, tau, (size_t)n * sizeof(double));
    if (w && w->open) {
        if ((rc = tlbf_state_desc_q(sys, st, r->qd, r->ud))) { free(trow); return rc; }
        double chk[5] = {cerr, sp, lmis, amis, cf};
        rc = tlbf_sto_writer_row(&w->q, t, r->qd, err);
        if (!rc) rc = tlbf_sto_writer_row(&w->u, t, r->ud, err);
        if (!rc) rc = tlbf_sto_writer_row(&w->task, t, trow, err);
        if (!rc) rc = tlbf_sto_writer_row(&w->tau, t, tau, err);
        if (!rc && w->have_lambda) rc = tlbf_sto_writer_row(&w->lambda, t, r->lambda_fd, err);
        if (!rc) rc = tlbf_sto_writer_row(&w->checks, t, chk, err);
        if (rc) { free(trow); return rc; }
    }
    free(trow);
    /* divergence */
    if (cerr > r->constraint_bound)
        return tlbf_error_set(err, TLBF_EDIVERGED,
                              "constraint error %.3g exceeds the bound %.3g at t = %.6g s", cerr,
                              r->constraint_bound, t);
    if (!(emax <= r->task_bound))
        return tlbf_error_set(err, TLBF_EDIVERGED,
                              "task error %.3g exceeds the bound %.3g at t = %.6g s (divergence)",
                              emax, r->task_bound, t);
    return 0;
}

static double cpu_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Simulate one prepared variant. */
static int simulate(run *r, const tlbf_scenario_options *opt, tlbf_variant_result *vr, tlbf_error *err)
{
    const tlbf_scenario *sc = r->sc;
    const tlbf_system *sys = r->sys;
    double T = opt && opt->duration > 0 ? opt->duration : sc->duration;
    writers w = {0};
    int rc = 0, cap = 0;
    vr->n = r->n; vr->mc = r->mc; vr->k = r->k; vr->np = r->np;
    if (opt && opt->out_dir && (rc = writers_open(&w, r, opt->out_dir, err))) {
        writers_close(&w);
        return rc;
    }
    r->zoh = sc->control_rate > 0;
    if (r->zoh) memcpy(r->tau_hold, r->ctl->tau, (size_t)r->n * sizeof(double));
    tlbf_integrator *it = NULL;
    double t0 = now_seconds(), c0 = cpu_seconds();
    rc = tlbf_integrator_create(sys, r->st, &sc->integrator, force_cb, r, &it, err);
    if (!rc) rc = sample(r, vr, &w, &cap, 0, err);
    long n_out = (long)ceil(T / sc->output_interval - 1e-9);
    double h = r->zoh ? 1.0 / sc->control_rate : 0;
    long n_ctl = r->zoh ? (long)ceil(T / h - 1e-9) : 0;
    long io = 1, ic = 1;
    while (!rc && (io <= n_out || (r->zoh && ic <= n_ctl))) {
        double to = io <= n_out ? fmin(io * sc->output_interval, T) : INFINITY;
        double tc = r->zoh && ic <= n_ctl ? fmin(ic * h, T) : INFINITY;
        double tn = fmin(to, tc);
        r->cb_rc = 0;
        rc = tlbf_integrator_step_to(it, tn, err);
        if (rc) {
            if (r->cb_rc) *err = r->cb_err;
            tlbf_error_prefix(err, "integration stopped at t = %.6g s: ",
                              tlbf_state_get_time(sys, r->st));
            break;
        }
        if (r->zoh && tc <= tn) {
            /* new control tick: the law on the state at the tick, held until the next */
            rc = control_at(r, r->st, err);
            if (rc) { tlbf_error_prefix(err, "at t = %.6g s: ", tn); break; }
            memcpy(r->tau_hold, r->ctl->tau, (size_t)r->n * sizeof(double));
            ++ic;
        }
        if (to <= tn) {
            rc = sample(r, vr, &w, &cap, io == n_out, err);
            ++io;
        }
    }
    double wall = now_seconds() - t0, cpu = cpu_seconds() - c0;
    if (it) tlbf_integrator_stats(it, &vr->steps, &vr->evaluations);
    tlbf_integrator_free(it);
    writers_close(&w);
    vr->wall_seconds = wall;
    vr->real_time_factor = wall > 0 ? vr->t_end / wall : INFINITY;
    vr->cpu_seconds = cpu;
    vr->cpu_real_time_factor = cpu > 0 ? vr->t_end / cpu : INFINITY;
    vr->control_evaluations = r->n_control;
    vr->max_passive_torque = r->max_passive;
    vr->max_torque = r->max_tau;
    vr->status = rc;
    if (rc) {
        if (rc != TLBF_EDIVERGED && rc != TLBF_ENOMEM && rc != TLBF_EIO) {
            /* anything that stops the run mid-way is a divergence to the user; keep the cause */
            char msg[TLBF_ERROR_MESSAGE_SIZE];
            snprintf(msg, sizeof msg, "%s", err->message);
            tlbf_error_set(err, TLBF_EDIVERGED, "%.900s", msg);
            rc = TLBF_EDIVERGED;
            vr->status = rc;
        }
        tlbf_error_prefix(err, "variant '%s': simulation stopped (results up to t = %.6g s kept): ",
                          r->vlabel, vr->t_end);
        snprintf(vr->message, sizeof vr->message, "%s", err->message);
    }
    return rc;
}

/* ------------------------------------------------------------------ plots */

static int plots_variant(const run *r, const tlbf_variant_result *vr, const char *dir, tlbf_error *err)
{
    int k = r->k, n = r->n, ns = vr->n_samples;
    if (ns < 2) return 0;
    double *xs = calloc((size_t)ns * (2 * k + n) + 1, sizeof(double));
    tlbf_plot_series *s1 = calloc(2 * (size_t)k + 1, sizeof *s1), *s2 = calloc((size_t)n + 1, sizeof *s2);
    if (!xs || !s1 || !s2) { free(xs); free(s1); free(s2); return tlbf_error_set(err, TLBF_ENOMEM, "out of memory"); }
    char (*lab)[96] = calloc(2 * (size_t)k + n + 1, sizeof *lab);
    int n1 = 0, n2 = 0;
    for (int i = 0; i < k && lab; ++i) {
        double *y = xs + (size_t)(2 * i) * ns, *yd = xs + (size_t)(2 * i + 1) * ns;
        for (int s = 0; s < ns; ++s) { y[s] = vr->x[(size_t)s * k + i]; yd[s] = vr->xd[(size_t)s * k + i]; }
        snprintf(lab[2 * i], 96, "%s", r->row_names[i]);
        snprintf(lab[2 * i + 1], 96, "%s desired", r->row_names[i]);
        s1[n1++] = (tlbf_plot_series){vr->t, y, ns, lab[2 * i], i % 10, 1};
        s1[n1++] = (tlbf_plot_series){vr->t, yd, ns, NULL, i % 10, 3};
    }
    for (int j = 0, c = 0; j < n && lab; ++j) {
        int passive = 0;
        for (int a = 0; a < r->np; ++a) passive |= r->pidx[a] == j;
        if (passive) continue;
        double *y = xs + (size_t)(2 * k + j) * ns;
        for (int s = 0; s < ns; ++s) y[s] = vr->tau[(size_t)s * n + j];
        snprintf(lab[2 * k + j], 96, "%s", tlbf_system_coordinate_name(r->sys, j));
        s2[n2++] = (tlbf_plot_series){vr->t, y, ns, lab[2 * k + j], c % 10, 1 + (c / 10)};
        ++c;
    }
    int rc = 0;
    if (lab) {
        tlbf_plot_panel p[2] = {{"Task response (dotted: desired)", "time (s)", "task coordinates (rad, m)", n1, s1},
                                {"Control torques (actuated coordinates)", "time (s)",
                                 "generalized force (N m, N)", n2, s2}};
        char title[256];
        snprintf(title, sizeof title, "%s - variant %s", r->sc->name, r->vlabel);
        char *base = path_join(dir, r->vlabel, "_response");
        rc = base ? tlbf_plot_write(base, title, 2, p, 0, 0, err) : tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
        free(base);
    }
    free(lab); free(xs); free(s1); free(s2);
    return rc;
}

/* The overlay figure (Fig. 7 layout): task rows of every variant, then the
 * named torques of every variant (variant 0 solid, 1 dashed, ...). */
static int plot_figure(const tlbf_scenario *sc, run *runs, const tlbf_scenario_result *res, const char *dir,
                       tlbf_error *err)
{
    int nv = res->n_variants, k = runs[0].k, nt = sc->n_figure_torques;
    int maxs = 0;
    for (int v = 0; v < nv; ++v) if (res->v[v].n_samples > maxs) maxs = res->v[v].n_samples;
    if (maxs < 2) return 0;
    size_t tot = (size_t)nv * (size_t)(k + nt) * (size_t)maxs;
    double *ys = calloc(tot + 1, sizeof(double));
    tlbf_plot_series *s1 = calloc((size_t)nv * k + 1, sizeof *s1), *s2 = calloc((size_t)nv * nt + 1, sizeof *s2);
    char (*lab)[128] = calloc((size_t)nv * (k + nt) + 1, sizeof *lab);
    if (!ys || !s1 || !s2 || !lab) { free(ys); free(s1); free(s2); free(lab); return tlbf_error_set(err, TLBF_ENOMEM, "out of memory"); }
    int n1 = 0, n2 = 0, li = 0;
    double *yp = ys;
    for (int i = 0; i < k; ++i)
        for (int v = 0; v < nv; ++v) {
            const tlbf_variant_result *vr = &res->v[v];
            if (i >= runs[v].k) continue;
            int keep = sc->n_figure_rows == 0;
            for (int f = 0; f < sc->n_figure_rows; ++f) keep |= !strcmp(sc->figure_rows[f], runs[v].row_names[i]);
            if (!keep) continue;
            for (int s = 0; s < vr->n_samples; ++s) yp[s] = vr->x[(size_t)s * vr->k + i];
            snprintf(lab[li], 128, "%s (%s)", runs[v].row_names[i], runs[v].vlabel);
            s1[n1++] = (tlbf_plot_series){vr->t, yp, vr->n_samples, lab[li++], i % 10, 1 + v};
            yp += maxs;
        }
    for (int j = 0; j < nt; ++j)
        for (int v = 0; v < nv; ++v) {
            const tlbf_variant_result *vr = &res->v[v];
            int c = tlbf_system_find_coordinate(runs[v].sys, sc->figure_torques[j]);
            if (c < 0) continue;
            for (int s = 0; s < vr->n_samples; ++s) yp[s] = vr->tau[(size_t)s * vr->n + c];
            snprintf(lab[li], 128, "tau %s (%s)", sc->figure_torques[j], runs[v].vlabel);
            s2[n2++] = (tlbf_plot_series){vr->t, yp, vr->n_samples, lab[li++], j % 10, 1 + v};
            yp += maxs;
        }
    tlbf_plot_panel p[2] = {{"Task response", "time (s)",
                             sc->figure_task_label ? sc->figure_task_label : "task coordinates (rad, m)", n1, s1},
                            {"Control torques", "time (s)", "torque (N m)", n2, s2}};
    char *base = path_join(dir, sc->figure_name ? sc->figure_name : sc->name, "");
    int rc = base ? tlbf_plot_write(base, sc->figure_title ? sc->figure_title : sc->name, nt > 0 ? 2 : 1, p,
                                    1000, nt > 0 ? 900 : 480, err)
                  : tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    free(base); free(ys); free(s1); free(s2); free(lab);
    return rc;
}

/* ---------------------------------------------------------------- summary */

static json_t *jnum(double v) { return isfinite(v) ? json_real(v) : json_null(); }

static int write_summary(const tlbf_scenario *sc, const tlbf_scenario_result *res, const char *dir,
                         tlbf_error *err)
{
    json_t *root = json_object();
    json_object_set_new(root, "scenario", json_string(sc->name));
    json_object_set_new(root, "model", json_string(sc->model));
    json_t *vs = json_array();
    for (int v = 0; v < res->n_variants; ++v) {
        const tlbf_variant_result *vr = &res->v[v];
        json_t *o = json_object();
        json_object_set_new(o, "variant", json_string(vr->variant));
        json_object_set_new(o, "status", json_string(vr->status ? tlbf_strerror(vr->status) : "ok"));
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
        json_object_set_new(o, "max_closed_form_error_orientation", jnum(vr->max_closed_form_error_orientation));
        json_object_set_new(o, "max_passive_torque", jnum(vr->max_passive_torque));
        json_object_set_new(o, "max_torque", jnum(vr->max_torque));
        json_object_set_new(o, "max_constraint_error", jnum(vr->max_constraint_error));
        json_object_set_new(o, "max_lambda_mismatch", jnum(vr->max_lambda_mismatch));
        json_object_set_new(o, "max_task_accel_error", jnum(vr->max_task_accel_error));
        json_object_set_new(o, "final_task_error", jnum(vr->final_task_error));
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
                json_object_set_new(o, "max_abs_torque_difference", jnum(res->max_dtau[v * res->n_compare + j]));
                json_object_set_new(o, "max_abs_torque", jnum(res->max_tau[0 * res->n_compare + j]));
                json_object_set_new(o, "max_abs_torque_variant", jnum(res->max_tau[v * res->n_compare + j]));
                json_array_append_new(cmp, o);
            }
        json_object_set_new(root, "torque_comparison", cmp);
        json_t *dx = json_array();
        for (int v = 0; v < res->n_variants; ++v) json_array_append_new(dx, jnum(res->max_dx[v]));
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

/* -------------------------------------------------------------------- run */

void tlbf_scenario_result_free(tlbf_scenario_result *res)
{
    if (!res) return;
    for (int v = 0; v < res->n_variants; ++v) {
        tlbf_variant_result *vr = &res->v[v];
        free(vr->variant); free(vr->t); free(vr->x); free(vr->xd); free(vr->tau);
        if (vr->row_names)
            for (int i = 0; i < vr->k; ++i) free(vr->row_names[i]);
        free(vr->row_names);
        if (vr->coord_names)
            for (int i = 0; i < vr->n; ++i) free(vr->coord_names[i]);
        free(vr->coord_names);
    }
    free(res->v); free(res->max_dtau); free(res->max_tau); free(res->max_dx);
    memset(res, 0, sizeof *res);
}

static char *sdup(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d) memcpy(d, s, n);
    return d;
}

static int make_dir(const char *dir, tlbf_error *err)
{
    /* mkdir -p */
    char *p = sdup(dir);
    if (!p) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    for (char *c = p + 1; ; ++c) {
        if (*c == '/' || *c == 0) {
            char save = *c;
            *c = 0;
            if (mkdir(p, 0777) != 0 && errno != EEXIST) {
                int e = errno;
                tlbf_error_set(err, TLBF_EIO, "%s: cannot create the output folder (%s)", p, strerror(e));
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

int tlbf_scenario_run(const tlbf_scenario *sc, const tlbf_scenario_options *opt,
                      tlbf_scenario_result *res, tlbf_error *err)
{
    memset(res, 0, sizeof *res);
    /* The matrices here are 13 x 13: OpenBLAS's worker threads only add wake-ups
     * (sched_yield spinning measured at 15% of a run on this 2-core machine) and
     * Simbody's LAPACK calls go through the same library. One thread. */
    openblas_set_num_threads(1);
    int nv = sc->n_variants;
    run *runs = calloc((size_t)nv, sizeof *runs);
    res->v = calloc((size_t)nv, sizeof *res->v);
    if (!runs || !res->v) { free(runs); free(res->v); res->v = NULL; return tlbf_error_set(err, TLBF_ENOMEM, "out of memory"); }
    res->n_variants = nv;
    int rc = 0;
    /* 1. prepare and check every variant before anything runs */
    for (int v = 0; v < nv && !rc; ++v) rc = prepare(&runs[v], sc, v, err);
    if (!rc && opt && opt->out_dir) rc = make_dir(opt->out_dir, err);
    for (int v = 0; v < nv; ++v) {
        tlbf_variant_result *vr = &res->v[v];
        vr->variant = sdup(runs[v].vlabel ? runs[v].vlabel : (sc->variants[v] ? sc->variants[v] : "default"));
        if (rc || !runs[v].sys) continue;
        vr->n = runs[v].n; vr->k = runs[v].k;
        vr->row_names = calloc((size_t)runs[v].k, sizeof(char *));
        vr->coord_names = calloc((size_t)runs[v].n, sizeof(char *));
        for (int i = 0; i < runs[v].k && vr->row_names; ++i) vr->row_names[i] = sdup(runs[v].row_names[i]);
        for (int i = 0; i < runs[v].n && vr->coord_names; ++i)
            vr->coord_names[i] = sdup(tlbf_system_coordinate_name(runs[v].sys, i));
    }
    /* 2. simulate every variant (a diverging one does not stop the others) */
    int first_rc = rc;
    tlbf_error first = {0};
    if (rc) first = *err;
    for (int v = 0; v < nv && !first_rc; ++v) {
        tlbf_error e = {0};
        int r = simulate(&runs[v], opt, &res->v[v], &e);
        if (r && !rc) { rc = r; first = e; }
        if (opt && opt->out_dir && sc->plots && !opt->no_plots) {
            tlbf_error pe = {0};
            int pr = plots_variant(&runs[v], &res->v[v], opt->out_dir, &pe);
            if (pr && !rc) { rc = pr; first = pe; }
        }
    }
    /* 3. comparisons against variant 0 */
    if (!first_rc) {
        int nt = sc->n_figure_torques;
        res->n_compare = nt;
        res->max_dtau = calloc((size_t)nv * nt + 1, sizeof(double));
        res->max_tau = calloc((size_t)nv * nt + 1, sizeof(double));
        res->max_dx = calloc((size_t)nv + 1, sizeof(double));
        const tlbf_variant_result *v0 = &res->v[0];
        for (int v = 0; v < nv && res->max_dtau && res->max_tau && res->max_dx; ++v) {
            const tlbf_variant_result *vr = &res->v[v];
            int ns = vr->n_samples < v0->n_samples ? vr->n_samples : v0->n_samples;
            double dx = 0;
            for (int s = 0; s < ns; ++s)
                for (int i = 0; i < vr->k && i < v0->k; ++i)
                    dx = fmax(dx, fabs(vr->x[(size_t)s * vr->k + i] - v0->x[(size_t)s * v0->k + i]));
            res->max_dx[v] = dx;
            for (int j = 0; j < nt; ++j) {
                int c0 = tlbf_system_find_coordinate(runs[0].sys, sc->figure_torques[j]);
                int c = tlbf_system_find_coordinate(runs[v].sys, sc->figure_torques[j]);
                double md = NAN, mt = NAN;
                if (c0 >= 0 && c >= 0) {
                    md = mt = 0;
                    for (int s = 0; s < ns; ++s) {
                        double a = vr->tau[(size_t)s * vr->n + c], b = v0->tau[(size_t)s * v0->n + c0];
                        md = fmax(md, fabs(a - b));
                        mt = fmax(mt, fabs(a));
                    }
                }
                res->max_dtau[v * nt + j] = md;
                res->max_tau[v * nt + j] = mt;
            }
        }
        if (opt && opt->out_dir) {
            tlbf_error e = {0};
            int r = write_summary(sc, res, opt->out_dir, &e);
            if (r && !rc) { rc = r; first = e; }
            if (sc->plots && !opt->no_plots && (sc->figure_name || nv > 1)) {
                r = plot_figure(sc, runs, res, opt->out_dir, &e);
                if (r && !rc) { rc = r; first = e; }
            }
        }
    }
    for (int v = 0; v < nv; ++v) run_free(&runs[v]);
    free(runs);
    if (rc && err) *err = first;
    return rc;
}
