/* scenario.c - the closed-loop simulation driver of task-control scenarios
 * (tlbf_control.h, docs/control.md).
 *
 * Every variant is prepared and checked before any simulation starts
 * (scenario_prepare.c). Then, per variant, the bridge integrates with the
 * control law (scenario_law.c) as its force callback: at every dynamics
 * evaluation, or at a fixed control rate with the torque held between ticks
 * (the integration is then split at the ticks so the hold is exact). At every
 * output sample the driver records q, u, the task, the torque and the
 * physical multipliers (from forward dynamics with that torque), and checks
 * the closed-form error response, S_p tau, the constraint errors and
 * divergence. The run stays within tlbf_run_limits (docs/limits.md). */
#define _POSIX_C_SOURCE 200809L
#include "scenario_internal.h"

#include <cblas.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define IDX(i, j, ld) ((size_t)(i) + (size_t)(j) * (size_t)(ld))

static int force_cb(void *user, const tlbf_system *sys, tlbf_state *view, double *tau)
{
    scenario_run *r = user;
    (void)sys;
    if (r->zoh) {
        memcpy(tau, r->tau_hold, (size_t)r->n * sizeof(double));
        return 0;
    }
    int rc = tlbf_scn_control_at(r, view, &r->cb_err);
    if (rc) {
        r->cb_rc = rc;
        return rc;
    }
    memcpy(tau, r->ctl->tau, (size_t)r->n * sizeof(double));
    return 0;
}

/* ---------------------------------------------------------------- samples */

/* Record one output sample at the state's time; checks and divergence. */
static int sample(scenario_run *r, tlbf_variant_result *vr, scenario_writers *w, int cap[4],
                  int last, tlbf_error *err)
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
    int rc = tlbf_scn_control_at(r, st, err);
    if (rc) return tlbf_error_prefix(err, "at t = %.6g s: ", t);
    if (r->zoh) {
        r->n_control = saved;
        r->max_passive = mp;
        r->max_tau = mt;
    }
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
        for (int j = 0; j < mc; ++j)
            cerr = fmax(cerr, fabs(r->phi[j]));
        if (r->buf.phi_constant && full) {
            /* the controller reuses Phi (linear couplings): confirm it against a fresh query
             * (the query costs as much as a control evaluation) */
            if ((rc = tlbf_constraint_jacobian(sys, st, r->Phi_check, err))) return rc;
            if ((rc = tlbf_constraint_bias(sys, st, r->phi, err))) return rc;
            double dmax = 0;
            for (size_t i = 0; i < (size_t)mc * (size_t)n; ++i)
                dmax = fmax(dmax, fabs(r->Phi_check[i] - r->buf.Phi[i]));
            for (int j = 0; j < mc; ++j)
                dmax = fmax(dmax, fabs(r->phi[j]));
            if (dmax > 1e-12)
                return tlbf_error_set(
                    err, TLBF_ENUMERIC,
                    "at t = %.6g s: the constraint Jacobian changed by %.3g although "
                    "every coupling is linear (or Phidot u is not zero)",
                    t, dmax);
        }
    }
    double lmis = 0, amis = 0;
    if (!r->zoh && full) {
        for (int j = 0; j < mc; ++j)
            lmis = fmax(lmis, fabs(r->lambda_fd[j] - r->ctl->lambda[j]));
        for (int i = 0; i < k; ++i) {
            double a = r->buf.Jdot_u[i];
            for (int j = 0; j < n; ++j)
                a += r->buf.J[IDX(i, j, k)] * r->udot[j];
            amis = fmax(amis, fabs(a - r->fstar[i]));
        }
    }
    double cf = 0, cfo = 0, emax = 0;
    double *trow = r->task_row;
    for (int i = 0; i < k; ++i) {
        double ecf = tlbf_second_order_response(r->kp[i], r->kv[i], r->e0[i], r->e0dot[i], t);
        double dev = r->e[i] - ecf;
        if (r->stack.tasks[r->row_task[i]].type == TLBF_TASK_ORIENTATION)
            cfo = fmax(cfo, fabs(dev));
        else
            cf = fmax(cf, fabs(dev));
        emax = fmax(emax, fabs(r->e[i]));
        trow[4 * i] = r->buf.x[i];
        trow[4 * i + 1] = r->xd[i];
        trow[4 * i + 2] = r->e[i];
        trow[4 * i + 3] = dev;
    }
    double sp = 0;
    for (int a = 0; a < r->np; ++a)
        sp = fmax(sp, fabs(tau[r->pidx[a]]));
    vr->max_closed_form_error = fmax(vr->max_closed_form_error, cf);
    vr->max_closed_form_error_orientation = fmax(vr->max_closed_form_error_orientation, cfo);
    vr->max_constraint_error = fmax(vr->max_constraint_error, cerr);
    vr->max_lambda_mismatch = fmax(vr->max_lambda_mismatch, lmis);
    vr->max_task_accel_error = fmax(vr->max_task_accel_error, amis);
    vr->final_task_error = emax;
    vr->t_end = t;
    if (r->mus && (rc = tlbf_scn_muscles_sample(r, st, tau, vr, w, err))) return rc;
    /* series */
    int need = vr->n_samples + 1;
    if (tlbf_array_reserve((void **)&vr->t, &cap[0], need, sizeof(double)) ||
        tlbf_array_reserve((void **)&vr->x, &cap[1], need, (size_t)k * sizeof(double)) ||
        tlbf_array_reserve((void **)&vr->xd, &cap[2], need, (size_t)k * sizeof(double)) ||
        tlbf_array_reserve((void **)&vr->tau, &cap[3], need, (size_t)n * sizeof(double)))
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    int s = vr->n_samples++;
    vr->t[s] = t;
    memcpy(vr->x + (size_t)s * k, r->buf.x, (size_t)k * sizeof(double));
    memcpy(vr->xd + (size_t)s * k, r->xd, (size_t)k * sizeof(double));
    memcpy(vr->tau + (size_t)s * n, tau, (size_t)n * sizeof(double));
    if (w && w->open) {
        if ((rc = tlbf_state_desc_q(sys, st, r->qd, r->ud))) return rc;
        double chk[5] = {cerr, sp, lmis, amis, cf};
        rc = tlbf_sto_writer_row(&w->q, t, r->qd, err);
        if (!rc) rc = tlbf_sto_writer_row(&w->u, t, r->ud, err);
        if (!rc) rc = tlbf_sto_writer_row(&w->task, t, trow, err);
        if (!rc) rc = tlbf_sto_writer_row(&w->tau, t, tau, err);
        if (!rc && w->have_lambda) rc = tlbf_sto_writer_row(&w->lambda, t, r->lambda_fd, err);
        if (!rc) rc = tlbf_sto_writer_row(&w->checks, t, chk, err);
        if (rc) return rc;
    }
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

/* The stop at the output row limit (the rows written so far are kept). */
static int row_limit(const scenario_run *r, const tlbf_run_limits *lim, double t, double T,
                     tlbf_error *err)
{
    return tlbf_error_set(err, TLBF_EMAXITER,
                          "variant '%s': the output row limit of %ld rows was reached at t = %.6g "
                          "of %.6g s (raise max_rows: tlbf --max-rows N, or \"limits\": "
                          "{\"max_rows\": N} in a scenario; docs/limits.md)",
                          r->vlabel, lim->max_rows, t, T);
}

/* Simulate one prepared variant within the (resolved) limits. */
static int simulate(scenario_run *r, const tlbf_scenario_options *opt, const tlbf_run_limits *lim,
                    tlbf_variant_result *vr, tlbf_error *err)
{
    const tlbf_scenario *sc = r->sc;
    const tlbf_system *sys = r->sys;
    double T = opt && opt->duration > 0 ? opt->duration : sc->duration;
    scenario_writers w = {0};
    int rc = 0, cap[4] = {0};
    vr->n = r->n;
    vr->mc = r->mc;
    vr->k = r->k;
    vr->np = r->np;
    if (opt && opt->out_dir && (rc = tlbf_scn_writers_open(&w, r, opt->out_dir, err))) {
        tlbf_scn_writers_close(&w);
        return rc;
    }
    r->zoh = sc->control_rate > 0;
    if (r->zoh) memcpy(r->tau_hold, r->ctl->tau, (size_t)r->n * sizeof(double));
    tlbf_integrator *it = NULL;
    char what[160];
    snprintf(what, sizeof what, "variant '%s'", r->vlabel);
    double t0 = now_seconds(), c0 = cpu_seconds();
    rc = tlbf_integrator_create(sys, r->st, &sc->integrator, force_cb, r, &it, err);
    if (!rc) rc = tlbf_integrator_set_limits(it, lim, what, T, err);
    if (!rc) rc = sample(r, vr, &w, cap, 0, err);
    /* T <= TLBF_MAX_DURATION and interval >= TLBF_SCENARIO_MIN_INTERVAL (checked
     * before the run): at most 1e11 samples and ticks, which a long holds */
    long n_out = (long)ceil(T / sc->output_interval - 1e-9);
    double h = r->zoh ? 1.0 / sc->control_rate : 0;
    long n_ctl = r->zoh ? (long)ceil(T / h - 1e-9) : 0;
    long io = 1, ic = 1;
    while (!rc && (io <= n_out || (r->zoh && ic <= n_ctl))) {
        double to = io <= n_out ? fmin((double)io * sc->output_interval, T) : INFINITY;
        double tc = r->zoh && ic <= n_ctl ? fmin((double)ic * h, T) : INFINITY;
        double tn = fmin(to, tc);
        r->cb_rc = 0;
        rc = tlbf_integrator_step_to(it, tn, err);
        if (rc) {
            if (r->cb_rc) *err = r->cb_err;
            if (rc != TLBF_EMAXITER)
                tlbf_error_prefix(
                    err, "integration stopped at t = %.6g s: ", tlbf_state_get_time(sys, r->st));
            break;
        }
        if (r->zoh && tc <= tn) {
            /* new control tick: the law on the state at the tick, held until the next */
            rc = tlbf_scn_control_at(r, r->st, err);
            if (rc) {
                tlbf_error_prefix(err, "at t = %.6g s: ", tn);
                break;
            }
            memcpy(r->tau_hold, r->ctl->tau, (size_t)r->n * sizeof(double));
            ++ic;
        }
        if (to <= tn) {
            if (vr->n_samples >= lim->max_rows) {
                rc = row_limit(r, lim, tn, T, err);
                break;
            }
            rc = sample(r, vr, &w, cap, io == n_out, err);
            ++io;
        }
    }
    double wall = now_seconds() - t0, cpu = cpu_seconds() - c0;
    if (it) tlbf_integrator_stats(it, &vr->steps, &vr->evaluations);
    tlbf_integrator_free(it);
    tlbf_scn_writers_close(&w);
    vr->wall_seconds = wall;
    vr->real_time_factor = wall > 0 ? vr->t_end / wall : INFINITY;
    vr->cpu_seconds = cpu;
    vr->cpu_real_time_factor = cpu > 0 ? vr->t_end / cpu : INFINITY;
    vr->control_evaluations = r->n_control;
    vr->max_passive_torque = r->max_passive;
    vr->max_torque = r->max_tau;
    vr->status = rc;
    if (rc) {
        const char *src = sc->source ? sc->source : "scenario";
        if (rc != TLBF_EDIVERGED && rc != TLBF_ENOMEM && rc != TLBF_EIO && rc != TLBF_EMAXITER) {
            /* anything that stops the run mid-way is a divergence to the user; keep the cause */
            char msg[TLBF_ERROR_MESSAGE_SIZE];
            snprintf(msg, sizeof msg, "%s", err->message);
            tlbf_error_set(err, TLBF_EDIVERGED, "%.900s", msg);
            rc = TLBF_EDIVERGED;
            vr->status = rc;
        }
        if (rc == TLBF_EMAXITER) /* the message names the variant and the bound */
            tlbf_error_prefix(err, "%s: simulation stopped (results up to t = %.6g s kept): ", src,
                              vr->t_end);
        else
            tlbf_error_prefix(err,
                              "%s: variant '%s': simulation stopped (results up to t = %.6g s "
                              "kept): ",
                              src, r->vlabel, vr->t_end);
        snprintf(vr->message, sizeof vr->message, "%s", err->message);
    }
    return rc;
}

/* -------------------------------------------------------------------- run */

void tlbf_scenario_result_free(tlbf_scenario_result *res)
{
    if (!res) return;
    for (int v = 0; v < res->n_variants; ++v) {
        tlbf_variant_result *vr = &res->v[v];
        free(vr->variant);
        free(vr->t);
        free(vr->x);
        free(vr->xd);
        free(vr->tau);
        if (vr->row_names)
            for (int i = 0; i < vr->k; ++i)
                free(vr->row_names[i]);
        free(vr->row_names);
        if (vr->coord_names)
            for (int i = 0; i < vr->n; ++i)
                free(vr->coord_names[i]);
        free(vr->coord_names);
    }
    free(res->v);
    free(res->max_dtau);
    free(res->max_tau);
    free(res->max_dx);
    memset(res, 0, sizeof *res);
}

/* Values a caller (the CLI's overrides, a program) may set after reading:
 * the same ranges as the reader, so no run starts that cannot finish. */
static int check_run_values(const tlbf_scenario *sc, const tlbf_scenario_options *opt,
                            tlbf_error *err)
{
    const char *src = sc->source ? sc->source : "scenario";
    double T = opt && opt->duration > 0 ? opt->duration : sc->duration;
    if (!(T > 0 && T <= TLBF_MAX_DURATION))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: duration %g s is outside the accepted range "
                              "(0, %g] s (docs/limits.md)",
                              src, T, TLBF_MAX_DURATION);
    if (!(sc->output_interval >= TLBF_SCENARIO_MIN_INTERVAL &&
          sc->output_interval <= TLBF_MAX_DURATION))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: output interval %g s is outside the accepted "
                              "range [%g, %g] s (docs/limits.md)",
                              src, sc->output_interval, TLBF_SCENARIO_MIN_INTERVAL,
                              TLBF_MAX_DURATION);
    if (!(sc->control_rate >= 0 && sc->control_rate <= TLBF_SCENARIO_MAX_RATE))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: control rate %g Hz is outside the accepted "
                              "range 0 or (0, %g] Hz (docs/limits.md)",
                              src, sc->control_rate, TLBF_SCENARIO_MAX_RATE);
    double hmax = sc->integrator.max_step, acc = sc->integrator.accuracy;
    if (!(hmax == 0 || (hmax >= TLBF_SCENARIO_MIN_MAX_STEP && hmax <= TLBF_MAX_DURATION)))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: integrator max_step %g s is outside the accepted "
                              "range 0 or [%g, %g] s (docs/limits.md)",
                              src, hmax, TLBF_SCENARIO_MIN_MAX_STEP, TLBF_MAX_DURATION);
    if (!(acc >= TLBF_SCENARIO_MIN_ACCURACY && acc <= 0.5))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: integrator accuracy %g is outside the accepted "
                              "range [%g, 0.5] (docs/limits.md)",
                              src, acc, TLBF_SCENARIO_MIN_ACCURACY);
    /* names that become files: every variant, and the overlay figure's */
    int overlay = sc->figure_name || sc->n_variants > 1;
    for (int v = 0; v < sc->n_variants; ++v)
        if (sc->variants[v] && tlbf_output_name_check(sc->variants[v], "variant", err))
            return tlbf_error_prefix(err, "%s: ", src);
    if (overlay &&
        tlbf_output_name_check(sc->figure_name ? sc->figure_name : sc->name,
                               sc->figure_name ? "figure.name" : "scenario name", err))
        return tlbf_error_prefix(err, "%s: ", src);
    return 0;
}

/* Figure torques and task rows of every variant against variant 0 at the
 * common samples. */
static void compare_variants(const tlbf_scenario *sc, const scenario_run *runs,
                             tlbf_scenario_result *res)
{
    int nv = res->n_variants, nt = sc->n_figure_torques;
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
}

/* Names of the rows and coordinates into each variant's result. */
static void name_results(const tlbf_scenario *sc, const scenario_run *runs, int ready,
                         tlbf_scenario_result *res)
{
    for (int v = 0; v < res->n_variants; ++v) {
        tlbf_variant_result *vr = &res->v[v];
        vr->variant = tlbf_strdup(runs[v].vlabel ? runs[v].vlabel
                                                 : (sc->variants[v] ? sc->variants[v] : "default"));
        if (!ready || !runs[v].sys) continue;
        vr->n = runs[v].n;
        vr->k = runs[v].k;
        vr->row_names = calloc((size_t)runs[v].k, sizeof(char *));
        vr->coord_names = calloc((size_t)runs[v].n, sizeof(char *));
        for (int i = 0; i < runs[v].k && vr->row_names; ++i)
            vr->row_names[i] = tlbf_strdup(runs[v].row_names[i]);
        for (int i = 0; i < runs[v].n && vr->coord_names; ++i)
            vr->coord_names[i] = tlbf_strdup(tlbf_system_coordinate_name(runs[v].sys, i));
    }
}

/* A failure writing a figure or the summary, with the scenario file named. */
static void keep_first(const tlbf_scenario *sc, int r, tlbf_error *e, int *rc, tlbf_error *first)
{
    if (!r || *rc) return;
    *rc = r;
    *first = *e;
    tlbf_error_prefix(first, "%s: ", sc->source ? sc->source : "scenario");
}

int tlbf_scenario_run_limited(const tlbf_scenario *sc, const tlbf_scenario_options *opt,
                              const tlbf_run_limits *limits, tlbf_scenario_result *res,
                              tlbf_error *err)
{
    memset(res, 0, sizeof *res);
    int rc = check_run_values(sc, opt, err);
    if (rc) return rc;
    /* limits: the caller's positive fields over the scenario's over the defaults */
    tlbf_run_limits lim = sc->limits;
    if (limits) {
        if (limits->max_steps > 0) lim.max_steps = limits->max_steps;
        if (limits->max_rows > 0) lim.max_rows = limits->max_rows;
        if (limits->max_wall_seconds > 0) lim.max_wall_seconds = limits->max_wall_seconds;
        lim.progress = limits->progress;
        lim.progress_user = limits->progress_user;
        lim.progress_interval = limits->progress_interval;
    }
    tlbf_run_limits_resolve(&lim);
    /* The matrices here are 13 x 13: OpenBLAS's worker threads only add wake-ups
     * (sched_yield spinning measured at 15% of a run on this 2-core machine) and
     * Simbody's LAPACK calls go through the same library. One thread. */
    openblas_set_num_threads(1);
    int nv = sc->n_variants;
    scenario_run *runs = calloc((size_t)nv, sizeof *runs);
    res->v = calloc((size_t)nv, sizeof *res->v);
    if (!runs || !res->v) {
        free(runs);
        free(res->v);
        res->v = NULL;
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    }
    res->n_variants = nv;
    /* 1. prepare and check every variant before anything runs */
    for (int v = 0; v < nv && !rc; ++v)
        rc = tlbf_scn_prepare(&runs[v], sc, v, err);
    if (!rc && opt && opt->out_dir) rc = tlbf_scn_make_dir(opt->out_dir, err);
    name_results(sc, runs, !rc, res);
    /* 2. simulate every variant (a diverging one does not stop the others) */
    int first_rc = rc;
    tlbf_error first = {0};
    if (rc) first = *err;
    int plots = opt && opt->out_dir && sc->plots && !opt->no_plots;
    for (int v = 0; v < nv && !first_rc; ++v) {
        tlbf_error e = {0};
        int r = simulate(&runs[v], opt, &lim, &res->v[v], &e);
        if (r && !rc) {
            rc = r;
            first = e;
        }
        if (plots)
            keep_first(sc, tlbf_scn_plots_variant(&runs[v], &res->v[v], opt->out_dir, &e), &e, &rc,
                       &first);
    }
    /* 3. comparisons against variant 0, the summary and the overlay figure */
    if (!first_rc) {
        compare_variants(sc, runs, res);
        if (opt && opt->out_dir) {
            tlbf_error e = {0};
            keep_first(sc, tlbf_scn_write_summary(sc, res, opt->out_dir, &e), &e, &rc, &first);
            if (plots && (sc->figure_name || nv > 1))
                keep_first(sc, tlbf_scn_plot_figure(sc, runs, res, opt->out_dir, &e), &e, &rc,
                           &first);
        }
    }
    for (int v = 0; v < nv; ++v)
        tlbf_scn_run_free(&runs[v]);
    free(runs);
    if (rc && err) *err = first;
    return rc;
}

int tlbf_scenario_run(const tlbf_scenario *sc, const tlbf_scenario_options *opt,
                      tlbf_scenario_result *res, tlbf_error *err)
{
    return tlbf_scenario_run_limited(sc, opt, NULL, res, err);
}
