/* scenario_muscles.c - muscle actuation of a scenario run (docs/control.md,
 * "Muscle actuation"; docs/math.md sec. 6): at every control evaluation the
 * activations from min ||a||^2 s.t. (45), 0 <= a <= 1, with
 * G = Jbar^T Theta^T and rhs = Lambda f* + mu + p - Jbar^T Phi^T (alpha + rho)
 * from the control algebra; declared torque actuators always in the QP,
 * reserves only when the muscles cannot meet (45); optional first-order
 * activation dynamics between the QP's command and the muscle, advanced at
 * the control ticks. Allocation-free per evaluation. */
#include "scenario_internal.h"

#include <cblas.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tlbf_muscle.h"

void tlbf_scn_muscles_free(scenario_run *r)
{
    scenario_muscles *m = r->mus;
    if (!m) return;
    tlbf_effort_free(m->eff);
    tlbf_muscle_set_free(m->set);
    double *arrays[] = {m->act_force, m->G,    m->rhs,  m->w,    m->cmd,    m->a,
                        m->x,         m->held, m->tau,  m->udot, m->lambda, m->phi,
                        m->st,        m->sa,   m->sres, m->qrow, m->arow};
    for (size_t k = 0; k < sizeof arrays / sizeof arrays[0]; ++k)
        free(arrays[k]);
    free(m->act_coord);
    free(m);
    r->mus = NULL;
}

/* The system coordinate of actuator name `name` ("actuation.torques" or
 * ".reserves"); each coordinate at most once over both lists. */
static int resolve_actuator(scenario_run *r, const char *list, const char *name, int j,
                            tlbf_error *err)
{
    scenario_muscles *m = r->mus;
    int c = tlbf_system_find_coordinate(r->sys, name);
    if (c < 0)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "actuation.%s: '%s' is not an unlocked coordinate of the model", list,
                              name);
    for (int i = 0; i < j; ++i)
        if (m->act_coord[i] == c)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "actuation.%s: coordinate '%s' already has an actuator (each "
                                  "coordinate at most once in torques and reserves)",
                                  list, name);
    m->act_coord[j] = c;
    return 0;
}

static int alloc_muscle_arrays(scenario_muscles *m, int n, int k, int mc, tlbf_error *err)
{
    int na = m->n_tq + m->n_res;
    struct {
        double **p;
        size_t count;
    } arrays[] = {{&m->act_force, (size_t)na}, {&m->G, (size_t)k * n},      {&m->rhs, (size_t)k},
                  {&m->w, (size_t)n},          {&m->cmd, (size_t)m->r},     {&m->a, (size_t)m->r},
                  {&m->x, (size_t)na},         {&m->held, (size_t)m->r},    {&m->tau, (size_t)n},
                  {&m->udot, (size_t)n},       {&m->lambda, (size_t)mc},    {&m->phi, (size_t)mc},
                  {&m->qrow, (size_t)na + 8},  {&m->arow, 2 * (size_t)m->r}};
    for (size_t i = 0; i < sizeof arrays / sizeof arrays[0]; ++i)
        if (!(*arrays[i].p = calloc(arrays[i].count + 1, sizeof(double))))
            return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    if (!(m->act_coord = calloc((size_t)na + 1, sizeof(int))))
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    return 0;
}

int tlbf_scn_muscles_prepare(scenario_run *r, tlbf_error *err)
{
    const tlbf_scenario *sc = r->sc;
    if (!sc->muscles) return 0;
    if (sc->activation_time_constant > 0 && !(sc->control_rate > 0))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "actuation.activation_time_constant needs a control rate "
                              "(\"control\": {\"rate\": Hz}): the activations follow the QP's "
                              "command between control ticks");
    scenario_muscles *m = calloc(1, sizeof *m);
    if (!m) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    r->mus = m;
    m->first_bad_t = m->last_bad_t = m->max_resid_t = m->unsolved_t = NAN;
    int rc = tlbf_muscle_set_create(r->sys, TLBF_PATHS_ANALYTIC, &m->set, err);
    if (rc) return rc;
    m->r = tlbf_muscle_set_count(m->set);
    if (m->r == 0)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "\"actuation\": \"muscles\" but model '%s' has no muscles",
                              tlbf_system_desc(r->sys)->name);
    tlbf_effort_options o;
    tlbf_effort_options_default(&o);
    o.solver = sc->muscle_solver;
    o.physiology = sc->muscle_physiology;
    /* the plant's muscles are tlbf's (OpenSim 4's rigid tendon): the law's
     * F_ii must be theirs whatever the model file's age */
    o.rules = TLBF_OPENSIM_4;
    o.skip_unsolved = 1; /* a path the engine cannot solve drops that muscle there, reported */
    m->n_tq = sc->n_torque_actuators;
    m->n_res = sc->n_reserves;
    if (m->n_tq + m->n_res > r->n)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "actuation: %d torque actuators and reserves for %d coordinates "
                              "(each coordinate at most once)",
                              m->n_tq + m->n_res, r->n);
    if ((rc = tlbf_effort_create(m->set, &o, &m->eff, err)) ||
        (rc = alloc_muscle_arrays(m, r->n, r->k, r->mc, err)))
        return rc;
    for (int j = 0; j < m->n_tq && !rc; ++j) {
        rc = resolve_actuator(r, "torques", sc->torque_actuators[j], j, err);
        m->act_force[j] = sc->torque_optimal_force;
    }
    for (int j = 0; j < m->n_res && !rc; ++j) {
        rc = resolve_actuator(r, "reserves", sc->reserves[j], m->n_tq + j, err);
        m->act_force[m->n_tq + j] = sc->reserve_optimal_force;
    }
    return rc;
}

/* G = Jbar^T Theta^T (k x n) and rhs = Lambda f* + mu + p - Jbar^T Phi^T
 * (alpha + rho) of (45) from the algebra just computed. */
static void law_rows(scenario_run *r)
{
    scenario_muscles *m = r->mus;
    const tlbf_control *c = r->ctl;
    int n = r->n, k = r->k, mc = r->mc;
    cblas_dgemm(CblasColMajor, CblasTrans, CblasTrans, k, n, n, 1.0, c->Jbar, n, c->Theta, n, 0.0,
                m->G, k);
    memset(m->w, 0, sizeof(double) * (size_t)n);
    if (mc > 0) {
        for (int j = 0; j < mc; ++j)
            m->lambda[j] = c->alpha[j] + c->rho[j];
        cblas_dgemv(CblasColMajor, CblasTrans, mc, n, 1.0, r->buf.Phi, mc, m->lambda, 1, 0.0, m->w,
                    1);
    }
    for (int i = 0; i < k; ++i)
        m->rhs[i] = c->mu[i] + c->p[i];
    cblas_dgemv(CblasColMajor, CblasNoTrans, k, k, 1.0, c->Lambda, k, r->fstar, 1, 1.0, m->rhs, 1);
    cblas_dgemv(CblasColMajor, CblasTrans, n, k, -1.0, c->Jbar, n, m->w, 1, 1.0, m->rhs, 1);
}

/* The QP: muscles and torque actuators; when that cannot meet (45), with the
 * reserves too. Returns 0 or TLBF_EINFEASIBLE (cmd, x the best point), or
 * another code. */
static int solve_law(scenario_run *r, tlbf_state *st, tlbf_error *err)
{
    scenario_muscles *m = r->mus;
    m->reserve_used = 0;
    memset(m->x, 0, sizeof(double) * (size_t)(m->n_tq + m->n_res));
    int rc = tlbf_activation_qp_actuated(m->eff, st, r->k, m->G, r->k, m->rhs, m->n_tq,
                                         m->act_coord, m->act_force, m->cmd, m->x, &m->last, err);
    m->muscle_resid = rc == TLBF_EINFEASIBLE ? m->last.residual : 0.0;
    if (rc == TLBF_EINFEASIBLE && m->n_res > 0) {
        rc = tlbf_activation_qp_actuated(m->eff, st, r->k, m->G, r->k, m->rhs, m->n_tq + m->n_res,
                                         m->act_coord, m->act_force, m->cmd, m->x, &m->last, err);
        m->reserve_used = 1;
    }
    return rc;
}

/* The applied activations: the command, or with activation dynamics the
 * first-order response to the command held since the last tick, advanced
 * only at a tick (samples between ticks see the held value). */
static void applied_activations(scenario_run *r, double t)
{
    scenario_muscles *m = r->mus;
    double tc = r->sc->activation_time_constant;
    size_t bytes = sizeof(double) * (size_t)m->r;
    if (!(tc > 0)) {
        memcpy(m->a, m->cmd, bytes);
        return;
    }
    double h = 1.0 / r->sc->control_rate;
    if (!m->started) {
        /* the run starts settled at the initial command */
        memcpy(m->a, m->cmd, bytes);
        memcpy(m->held, m->cmd, bytes);
        m->started = 1;
        m->tick = t;
        m->next_tick = t + h;
        return;
    }
    if (t < m->next_tick - 1e-9 * h) return;
    double decay = exp(-(t - m->tick) / tc);
    for (int i = 0; i < m->r; ++i)
        m->a[i] = m->held[i] + (m->a[i] - m->held[i]) * decay;
    memcpy(m->held, m->cmd, bytes);
    m->tick = t;
    m->next_tick = t + h;
}

static void count_evaluation(scenario_muscles *m, int rc, int shortfall, double t)
{
    ++m->solves;
    if (!shortfall) return;
    ++m->infeasible;
    if (isnan(m->first_bad_t)) m->first_bad_t = t;
    m->last_bad_t = t;
    if (!(m->muscle_resid <= m->max_resid)) {
        m->max_resid = m->muscle_resid;
        m->max_resid_t = t;
    }
    if (rc) {
        ++m->unmet;
        return;
    }
    ++m->reserve_steps;
    for (int j = m->n_tq; j < m->n_tq + m->n_res; ++j)
        m->max_reserve = fmax(m->max_reserve, fabs(m->act_force[j] * m->x[j]));
}

int tlbf_scn_muscles_law(scenario_run *r, tlbf_state *st, tlbf_error *err)
{
    scenario_muscles *m = r->mus;
    double t = tlbf_state_get_time(r->sys, st);
    law_rows(r);
    tlbf_error qerr = {0};
    int rc = solve_law(r, st, &qerr);
    if (rc && rc != TLBF_EINFEASIBLE) {
        if (err) *err = qerr;
        return tlbf_error_prefix(err, "muscle actuation at t = %.6g s: ", t);
    }
    m->last_rc = rc;
    m->t_last = t;
    count_evaluation(m, rc, rc || m->reserve_used, t);
    if (m->last.unsolved > 0 && m->unsolved++ == 0) {
        m->unsolved_t = t;
        m->unsolved_muscle = m->last.first_unsolved;
    }
    applied_activations(r, t);
    /* tau = B^T a + tau_passive + the actuators' forces */
    int n = r->n, mc = r->mc;
    const double *BT = tlbf_effort_last_BT(m->eff);
    memcpy(m->tau, tlbf_effort_last_tau_passive(m->eff), sizeof(double) * (size_t)n);
    cblas_dgemv(CblasColMajor, CblasNoTrans, n, m->r, 1.0, BT, n, m->a, 1, 1.0, m->tau, 1);
    int na = m->n_tq + (m->reserve_used ? m->n_res : 0);
    for (int j = 0; j < na; ++j)
        m->tau[m->act_coord[j]] += m->act_force[j] * m->x[j];
    tlbf_control *c = r->ctl;
    memcpy(c->tau, m->tau, sizeof(double) * (size_t)n);
    /* the multipliers this torque produces: alpha + rho - Phibar^T tau (docs/math.md sec. 2) */
    for (int j = 0; j < mc; ++j)
        c->lambda[j] = c->alpha[j] + c->rho[j];
    if (mc > 0)
        cblas_dgemv(CblasColMajor, CblasTrans, n, mc, -1.0, c->Phibar, n, m->tau, 1, 1.0, c->lambda,
                    1);
    return 0;
}

/* |J udot + Jdot u - f*| with udot from forward dynamics under tau, and
 * |phi|, at st. */
static int sample_checks(scenario_run *r, tlbf_state *st, const double *tau, double *accel,
                         double *cerr, tlbf_error *err)
{
    scenario_muscles *m = r->mus;
    int n = r->n, k = r->k, mc = r->mc;
    int rc = tlbf_forward_dynamics(r->sys, st, tau, m->udot, m->lambda, err);
    if (!rc && mc > 0) rc = tlbf_constraint_errors(r->sys, st, m->phi, err);
    if (rc) return rc;
    *accel = 0;
    for (int i = 0; i < k; ++i) {
        double acc = r->buf.Jdot_u[i];
        for (int j = 0; j < n; ++j)
            acc += r->buf.J[(size_t)i + (size_t)k * j] * m->udot[j];
        *accel = fmax(*accel, fabs(acc - r->fstar[i]));
    }
    *cerr = 0;
    for (int j = 0; j < mc; ++j)
        *cerr = fmax(*cerr, fabs(m->phi[j]));
    return 0;
}

static int append_series(scenario_muscles *m, double t, tlbf_error *err)
{
    int need = m->ns + 1;
    if (tlbf_array_reserve((void **)&m->st, &m->cap_t, need, sizeof(double)) ||
        tlbf_array_reserve((void **)&m->sa, &m->cap_a, need, (size_t)m->r * sizeof(double)) ||
        tlbf_array_reserve((void **)&m->sres, &m->cap_s, need, sizeof(double)))
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    m->st[m->ns] = t;
    memcpy(m->sa + (size_t)m->ns * m->r, m->a, (size_t)m->r * sizeof(double));
    m->sres[m->ns] = m->muscle_resid;
    m->ns = need;
    return 0;
}

static void record_stats(const scenario_muscles *m, tlbf_variant_result *vr)
{
    vr->n_muscles = m->r;
    vr->qp_solves = m->solves;
    vr->qp_infeasible = m->infeasible;
    vr->qp_reserve_used = m->reserve_steps;
    vr->qp_unmet = m->unmet;
    vr->first_infeasible_t = m->first_bad_t;
    vr->last_infeasible_t = m->last_bad_t;
    vr->max_infeasible_residual = m->max_resid;
    vr->max_infeasible_residual_t = m->max_resid_t;
    vr->max_reserve_force = m->max_reserve;
    vr->path_unsolved = m->unsolved;
    vr->path_unsolved_first_t = m->unsolved_t;
    if (m->unsolved)
        snprintf(vr->path_unsolved_muscle, sizeof vr->path_unsolved_muscle, "%s",
                 tlbf_muscle_set_desc(m->set, m->unsolved_muscle)->name);
}

/* One row of the _qp file: status, feasible, reserves used, U, the residual
 * of (45) left, the muscles' own shortfall, KKT, the task acceleration
 * error, the actuators' generalized forces. */
static int write_rows(scenario_run *r, scenario_writers *w, double t, double accel, tlbf_error *err)
{
    scenario_muscles *m = r->mus;
    int na = m->n_tq + m->n_res, rc;
    double *qrow = m->qrow;
    qrow[0] = (double)m->last.status;
    qrow[1] = m->last_rc == 0;
    qrow[2] = m->reserve_used;
    qrow[3] = m->last.U;
    qrow[4] = m->last.residual;
    qrow[5] = m->muscle_resid;
    qrow[6] = m->last.kkt;
    qrow[7] = accel;
    for (int j = 0; j < na; ++j)
        qrow[8 + j] = j < m->n_tq || m->reserve_used ? m->act_force[j] * m->x[j] : 0.0;
    memcpy(m->arow, m->a, sizeof(double) * (size_t)m->r);
    memcpy(m->arow + m->r, m->cmd, sizeof(double) * (size_t)m->r);
    rc = tlbf_sto_writer_row(&w->activations, t, m->arow, err);
    if (!rc) rc = tlbf_sto_writer_row(&w->qp, t, qrow, err);
    return rc;
}

int tlbf_scn_muscles_sample(scenario_run *r, tlbf_state *st, const double *tau,
                            tlbf_variant_result *vr, scenario_writers *w, tlbf_error *err)
{
    scenario_muscles *m = r->mus;
    if (!m) return 0;
    double t = tlbf_state_get_time(r->sys, st), accel = NAN, cerr = NAN;
    int rc = sample_checks(r, st, tau, &accel, &cerr, err);
    if (rc) return tlbf_error_prefix(err, "at t = %.6g s: ", t);
    if (vr->n_samples == 0) {
        vr->min_activation = INFINITY;
        vr->max_activation = -INFINITY;
    }
    for (int i = 0; i < m->r; ++i) {
        vr->min_activation = fmin(vr->min_activation, m->a[i]);
        vr->max_activation = fmax(vr->max_activation, m->a[i]);
    }
    if (m->last_rc == 0) {
        ++vr->feasible_samples;
        vr->max_task_accel_error_feasible = fmax(vr->max_task_accel_error_feasible, accel);
        vr->max_constraint_error_feasible = fmax(vr->max_constraint_error_feasible, cerr);
    } else {
        ++vr->infeasible_samples;
    }
    record_stats(m, vr);
    if ((rc = append_series(m, t, err))) return rc;
    return w && w->open && w->have_muscles ? write_rows(r, w, t, accel, err) : 0;
}
