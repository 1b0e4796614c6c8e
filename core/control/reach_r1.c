/* reach_r1.c - reconstruction R1 of the chapter's trajectory model
 * (docs/prediction.md, "R1"; tlbf_analysis.h has the law and its options):
 * the hand driven to x_f by the operational-space law (40) on the
 * constraint manifold, the posture descending a static effort U_s in the
 * task's null space, integrated by the bridge's error-controlled integrator.
 *
 * It lives in core/control because it is the control algebra of control.c
 * (tlbf_control_compute / tlbf_control_law, the fig7 scenarios' law) applied
 * to a posture workspace of core/analysis; core/analysis does not use
 * core/control, so the dependency stays one way. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_control.h"

#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define MAX_TASK_ROWS 3
#define MAX_P 64

struct tlbf_reach_r1 {
    tlbf_posture *ws;
    const tlbf_system *sys;
    tlbf_muscle_set *set;
    tlbf_reach_r1_options opt;
    double x_f[3];
    int hand_body;
    double hand_station[3];
    int n, mc, p, r, k;
    int axes[MAX_TASK_ROWS]; /* ground axes the task holds */
    tlbf_control *ctl;
    /* per-evaluation buffers, sized at create (no allocation while integrating) */
    double *M, *b, *g, *Phi, *Phidot_u, *J3, *J, *q, *u, *tau0, *grad, *qfd;
    double *l, *L, *ldot, *lo, *vo;
    double fstar[MAX_TASK_ROWS];
    int cb_rc;
    tlbf_error cb_err;
};

void tlbf_reach_r1_free(tlbf_reach_r1 *R)
{
    if (!R) return;
    tlbf_control_free(R->ctl);
    double *bufs[] = {R->M,    R->b,    R->g,   R->Phi, R->Phidot_u, R->J3,   R->J,  R->q, R->u,
                      R->tau0, R->grad, R->qfd, R->l,   R->L,        R->ldot, R->lo, R->vo};
    for (size_t i = 0; i < sizeof bufs / sizeof bufs[0]; ++i)
        free(bufs[i]);
    free(R);
}

static int check_options(const tlbf_reach_r1_options *o, tlbf_error *err)
{
    if (!(o->kp > 0) || !(o->kv > 0))
        return tlbf_error_set(err, TLBF_EINVAL, "reach R1: the gains kp = %g, kv = %g must be > 0",
                              o->kp, o->kv);
    if (!(o->k_U >= 0) || !(o->kv_posture >= 0))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "reach R1: k_U = %g and kv_posture = %g must be >= 0", o->k_U,
                              o->kv_posture);
    if (!(o->duration > 0) || !(o->output_interval > 0) || !(o->accuracy > 0) ||
        !(o->fd_step > 0) || o->knots < 0 || (o->axes & 7) == 0)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "reach R1: duration %g s, output interval %g s, accuracy %g, "
                              "difference step %g, knots %d, axes mask %d: each must be positive",
                              o->duration, o->output_interval, o->accuracy, o->fd_step, o->knots,
                              o->axes);
    return 0;
}

/* Rest lengths and reference speeds of criterion (91), as R3 reads them. */
static void criterion_constants(tlbf_reach_r1 *R)
{
    for (int i = 0; i < R->r; ++i) {
        const tlbf_muscle_desc *m = tlbf_muscle_set_desc(R->set, i);
        R->lo[i] = m->optimal_fiber_length + m->tendon_slack_length;
        double v = m->max_contraction_velocity > 0 ? m->max_contraction_velocity : 10.0;
        R->vo[i] = v * m->optimal_fiber_length;
    }
}

int tlbf_reach_r1_create(tlbf_posture *ws, int hand_body, const double hand_station[3],
                         const tlbf_reach_r1_options *opt, const double x_f[3], tlbf_reach_r1 **out,
                         tlbf_error *err)
{
    *out = NULL;
    int rc = check_options(opt, err);
    if (rc) return rc;
    tlbf_reach_r1 *R = calloc(1, sizeof *R);
    if (!R) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    R->ws = ws;
    R->set = tlbf_posture_muscle_set(ws);
    R->sys = tlbf_muscle_set_system(R->set);
    R->opt = *opt;
    memcpy(R->x_f, x_f, sizeof R->x_f);
    R->hand_body = hand_body;
    memcpy(R->hand_station, hand_station, sizeof R->hand_station);
    R->n = tlbf_system_n(R->sys);
    R->mc = tlbf_system_nc(R->sys);
    R->p = tlbf_posture_p(ws);
    R->r = tlbf_posture_muscles(ws);
    for (int a = 0; a < 3; ++a)
        if (opt->axes & (1 << a)) R->axes[R->k++] = a;
    size_t n = (size_t)R->n, mc = (size_t)(R->mc > 0 ? R->mc : 1), r = (size_t)R->r + 1;
    R->M = calloc(n * n, sizeof(double));
    R->b = calloc(n, sizeof(double));
    R->g = calloc(n, sizeof(double));
    R->Phi = calloc(mc * n, sizeof(double));
    R->Phidot_u = calloc(mc, sizeof(double));
    R->J3 = calloc(3 * n, sizeof(double));
    R->J = calloc(3 * n, sizeof(double));
    R->q = calloc(n, sizeof(double));
    R->u = calloc(n, sizeof(double));
    R->tau0 = calloc(n, sizeof(double));
    R->grad = calloc(n, sizeof(double));
    R->qfd = calloc(n, sizeof(double));
    R->l = calloc(r, sizeof(double));
    R->L = calloc(r * n, sizeof(double));
    R->ldot = calloc(r, sizeof(double));
    R->lo = calloc(r, sizeof(double));
    R->vo = calloc(r, sizeof(double));
    if (!R->M || !R->b || !R->g || !R->Phi || !R->Phidot_u || !R->J3 || !R->J || !R->q || !R->u ||
        !R->tau0 || !R->grad || !R->qfd || !R->l || !R->L || !R->ldot || !R->lo || !R->vo)
        rc = tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    if (!rc && R->k >= R->n)
        rc = tlbf_error_set(err, TLBF_EINVAL,
                            "reach R1: a %d-row hand task leaves no null space on %d coordinates",
                            R->k, R->n);
    if (!rc) rc = tlbf_control_alloc(R->n, R->mc, R->k, &R->ctl, err);
    if (!rc && R->mc > 0) {
        /* the dependent coordinates are the passive ones: S_p Phi^T = I */
        int idx[MAX_P], np = 0;
        for (int i = 0; i < R->n && np < MAX_P; ++i)
            if (tlbf_system_coordinate_is_dependent(R->sys, i)) idx[np++] = i;
        rc = tlbf_control_set_passive(R->ctl, np, idx, err);
    }
    if (rc) {
        tlbf_reach_r1_free(R);
        return rc;
    }
    criterion_constants(R);
    *out = R;
    return 0;
}

const tlbf_control *tlbf_reach_r1_control(const tlbf_reach_r1 *R)
{
    return R->ctl;
}

/* U_s = sum ((l_i - lo_i) / lo_i)^2 and grad_q U_s = L^T (2 (l - lo) / lo^2). */
static int lengths_effort(tlbf_reach_r1 *R, tlbf_state *st, double *Us, double *grad,
                          tlbf_error *err)
{
    int rc = tlbf_muscle_paths(R->set, st, R->l, grad ? R->L : NULL, NULL, err);
    if (rc) return rc;
    double U = 0;
    for (int i = 0; i < R->r; ++i) {
        double s = (R->l[i] - R->lo[i]) / R->lo[i];
        U += s * s;
        R->ldot[i] = 2 * s / R->lo[i]; /* dU_s/dl_i, kept for the product below */
    }
    *Us = U;
    if (grad)
        cblas_dgemv(CblasColMajor, CblasTrans, R->r, R->n, 1.0, R->L, R->r, R->ldot, 1, 0.0, grad,
                    1);
    return 0;
}

/* U(q) of eq. (52) by the posture workspace, and its gradient by central
 * differences in the independent coordinates (the QP's U has no analytic
 * derivative); the generalized force is put on the independent slots, whose
 * rows of E are the identity, so E^T grad = the manifold gradient. */
static int activation_effort(tlbf_reach_r1 *R, tlbf_state *st, double *Us, double *grad,
                             tlbf_error *err)
{
    tlbf_effort_result res;
    tlbf_posture_status status;
    tlbf_state_get_q(R->sys, st, R->qfd);
    int rc = tlbf_posture_effort(R->ws, R->qfd, R->opt.load_kg, NULL, &res, &status, err);
    if (!rc && !isfinite(res.U))
        rc = tlbf_error_set(err, TLBF_EINFEASIBLE,
                            "reach R1: the muscles cannot hold the posture (activation QP "
                            "infeasible): U_s is infinite there");
    if (rc) return rc;
    *Us = res.U;
    if (!grad) return 0;
    memset(grad, 0, (size_t)R->n * sizeof *grad);
    double h = R->opt.fd_step;
    for (int j = 0; j < R->p && !rc; ++j) {
        int c = tlbf_muscle_set_independent(R->set, j);
        double Uside[2];
        for (int side = 0; side < 2 && !rc; ++side) {
            tlbf_state_get_q(R->sys, st, R->qfd);
            R->qfd[c] += side ? -h : h;
            rc = tlbf_posture_effort(R->ws, R->qfd, R->opt.load_kg, NULL, &res, &status, err);
            Uside[side] = res.U;
        }
        if (!rc && !(isfinite(Uside[0]) && isfinite(Uside[1])))
            rc = tlbf_error_set(err, TLBF_EINFEASIBLE,
                                "reach R1: the activation QP is infeasible next to the posture");
        if (!rc) grad[c] = (Uside[0] - Uside[1]) / (2 * h);
    }
    return rc;
}

int tlbf_reach_r1_static_effort(tlbf_reach_r1 *R, tlbf_state *st, double *Us, double *grad,
                                tlbf_error *err)
{
    return R->opt.effort == TLBF_REACH_EFFORT_ACTIVATION ? activation_effort(R, st, Us, grad, err)
                                                         : lengths_effort(R, st, Us, grad, err);
}

/* M, b, g, Phi and the hand task's rows (J, Jdot u, x, xdot) at st, then the
 * algebra of docs/math.md sec. 2-4. */
static int task_quantities(tlbf_reach_r1 *R, tlbf_state *st, double *x, double *xdot,
                           tlbf_error *err)
{
    int n = R->n, k = R->k, body = R->hand_body;
    const double *station = R->hand_station;
    double x3[3], jb[3], jdu[MAX_TASK_ROWS];
    int rc = tlbf_mass_matrix(R->sys, st, R->M, err);
    if (!rc) rc = tlbf_coriolis(R->sys, st, R->b, err);
    if (!rc) rc = tlbf_gravity(R->sys, st, R->g, err);
    if (!rc && R->mc > 0) rc = tlbf_constraint_jacobian(R->sys, st, R->Phi, err);
    if (!rc && R->mc > 0) rc = tlbf_constraint_bias(R->sys, st, R->Phidot_u, err);
    if (!rc) rc = tlbf_station_position(R->sys, st, body, station, x3, err);
    if (!rc) rc = tlbf_station_jacobian(R->sys, st, body, station, R->J3, jb, err);
    if (rc) return rc;
    tlbf_state_get_u(R->sys, st, R->u);
    for (int i = 0; i < k; ++i) {
        int a = R->axes[i];
        double v = 0;
        for (int j = 0; j < n; ++j) {
            R->J[i + (size_t)k * j] = R->J3[a + 3 * (size_t)j];
            v += R->J3[a + 3 * (size_t)j] * R->u[j];
        }
        x[i] = x3[a];
        xdot[i] = v;
        jdu[i] = jb[a];
    }
    return tlbf_control_compute(R->ctl, R->M, R->b, R->g, R->mc > 0 ? R->Phi : NULL,
                                R->mc > 0 ? R->Phidot_u : NULL, R->J, jdu, err);
}

int tlbf_reach_r1_law(tlbf_reach_r1 *R, tlbf_state *st, double *tau, double *fstar,
                      double *tau_null, tlbf_error *err)
{
    int n = R->n, k = R->k;
    double x[MAX_TASK_ROWS], xdot[MAX_TASK_ROWS], Us;
    int rc = task_quantities(R, st, x, xdot, err);
    if (!rc) rc = tlbf_reach_r1_static_effort(R, st, &Us, R->grad, err);
    if (rc) return rc;
    for (int i = 0; i < k; ++i)
        R->fstar[i] = R->opt.kp * (R->x_f[R->axes[i]] - x[i]) - R->opt.kv * xdot[i];
    /* tau0 = b + g - k_U grad U_s - kv_posture M u */
    for (int i = 0; i < n; ++i)
        R->tau0[i] = R->b[i] + R->g[i] - R->opt.k_U * R->grad[i];
    cblas_dsymv(CblasColMajor, CblasLower, n, -R->opt.kv_posture, R->M, n, R->u, 1, 1.0, R->tau0,
                1);
    rc = tlbf_control_law(R->ctl, R->fstar, R->tau0, NULL, tau, NULL, err);
    if (rc) return rc;
    if (fstar) memcpy(fstar, R->fstar, (size_t)k * sizeof *fstar);
    if (tau_null)
        cblas_dgemv(CblasColMajor, CblasNoTrans, n, n, 1.0, R->ctl->NcT, n, R->tau0, 1, 0.0,
                    tau_null, 1);
    return 0;
}

static int force_cb(void *user, const tlbf_system *sys, tlbf_state *view, double *tau)
{
    tlbf_reach_r1 *R = user;
    (void)sys;
    R->cb_rc = tlbf_reach_r1_law(R, view, tau, NULL, NULL, &R->cb_err);
    return R->cb_rc;
}

static double cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int result_alloc(tlbf_reach_r1 *R, tlbf_reach_r1_result *res, tlbf_error *err)
{
    const tlbf_reach_r1_options *o = &R->opt;
    double count = ceil(o->duration / o->output_interval) + o->knots + 2;
    if (count > 1e7)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "reach R1: %g s at %g s per sample is over 10 million samples",
                              o->duration, o->output_interval);
    size_t c = (size_t)count, n = (size_t)R->n;
    res->n = R->n;
    res->capacity = (int)c;
    res->t = calloc(c, sizeof(double));
    res->q = calloc(c * n, sizeof(double));
    res->u = calloc(c * n, sizeof(double));
    res->hand = calloc(c * 3, sizeof(double));
    res->U = calloc(c, sizeof(double));
    res->Us = calloc(c, sizeof(double));
    if (!res->t || !res->q || !res->u || !res->hand || !res->U || !res->Us)
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    return 0;
}

/* Criterion (91) at st: U_s of the lengths, (ldot / v_o)^2 and the speed
 * terms; and the static effort U_s of the run (the same sum, or the QP's). */
static int criterion(tlbf_reach_r1 *R, tlbf_state *st, double *U, double *Us, tlbf_error *err)
{
    int rc = tlbf_muscle_paths(R->set, st, R->l, NULL, R->ldot, err);
    if (rc) return rc;
    double sum = 0, S = 0;
    for (int i = 0; i < R->r; ++i) {
        double s = (R->l[i] - R->lo[i]) / R->lo[i], v = R->ldot[i] / R->vo[i];
        S += s * s;
        sum += v * v;
    }
    tlbf_state_get_u(R->sys, st, R->u);
    for (int k = 0; k < R->opt.n_speed_terms; ++k) {
        double w = R->opt.speed_weights[k], v = R->u[R->opt.speed_coords[k]];
        sum += w * v * v;
    }
    *U = S + sum;
    if (R->opt.effort == TLBF_REACH_EFFORT_LENGTHS) {
        *Us = S;
        return 0;
    }
    return tlbf_reach_r1_static_effort(R, st, Us, NULL, err);
}

static int sample(tlbf_reach_r1 *R, tlbf_state *st, tlbf_reach_r1_result *res, tlbf_error *err)
{
    if (res->samples >= res->capacity)
        return tlbf_error_set(err, TLBF_EINVAL, "reach R1: more samples than sized for");
    int s = res->samples, n = R->n;
    res->t[s] = tlbf_state_get_time(R->sys, st);
    tlbf_state_get_q(R->sys, st, res->q + (size_t)n * s);
    tlbf_state_get_u(R->sys, st, res->u + (size_t)n * s);
    int rc = tlbf_station_position(R->sys, st, R->hand_body, R->hand_station,
                                   res->hand + 3 * (size_t)s, err);
    if (!rc) rc = criterion(R, st, &res->U[s], &res->Us[s], err);
    int which = -1;
    if (!rc && res->first_out_of_range < 0 &&
        !tlbf_posture_within_limits(R->ws, res->q + (size_t)n * s, &which)) {
        res->first_out_of_range = s;
        res->out_of_range_coordinate = which;
    }
    if (!rc) ++res->samples;
    return rc;
}

/* |Z^T E^T grad U_s| at st, Z an orthonormal basis of null(J E) (the task's
 * rows), by LAPACK's SVD. */
static int null_gradient(tlbf_reach_r1 *R, tlbf_state *st, double *out, tlbf_error *err)
{
    int n = R->n, p = R->p, k = R->k;
    double x[MAX_TASK_ROWS], xdot[MAX_TASK_ROWS], Us, gz[MAX_P], JE[MAX_TASK_ROWS * MAX_P];
    double sv[MAX_TASK_ROWS], Vt[MAX_P * MAX_P], superb[MAX_P], Udummy[1];
    double *E = malloc((size_t)n * p * sizeof *E);
    if (!E) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    int rc = p <= MAX_P ? task_quantities(R, st, x, xdot, err)
                        : tlbf_error_set(err, TLBF_EINVAL, "reach R1: over %d coordinates", MAX_P);
    if (!rc) rc = tlbf_reach_r1_static_effort(R, st, &Us, R->grad, err);
    if (!rc) rc = tlbf_muscle_set_constraint_basis(R->set, st, E, err);
    if (!rc) {
        cblas_dgemv(CblasColMajor, CblasTrans, n, p, 1.0, E, n, R->grad, 1, 0.0, gz, 1);
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, k, p, n, 1.0, R->J, k, E, n, 0.0, JE,
                    k);
        lapack_int info =
            LAPACKE_dgesvd(LAPACK_COL_MAJOR, 'N', 'A', k, p, JE, k, sv, Udummy, 1, Vt, p, superb);
        if (info != 0) rc = tlbf_error_set(err, TLBF_ENUMERIC, "reach R1: SVD of J E failed");
        int rank = 0;
        for (int i = 0; !rc && i < k && i < p; ++i)
            rank += sv[i] > 1e-10 * sv[0];
        double sum = 0;
        for (int i = rank; !rc && i < p; ++i) { /* rows rank.. of V^T span null(J E) */
            double d = 0;
            for (int j = 0; j < p; ++j)
                d += Vt[i + (size_t)p * j] * gz[j];
            sum += d * d;
        }
        *out = sqrt(sum);
    }
    free(E);
    return rc;
}

/* The samples' times: every output interval and every knot time, merged. */
static double next_time(const tlbf_reach_r1_options *o, double t)
{
    double T = o->duration, a = (floor(t / o->output_interval + 1e-9) + 1) * o->output_interval;
    double best = fmin(a, T);
    if (o->knots > 0) {
        double h = T / o->knots, b = (floor(t / h + 1e-9) + 1) * h;
        best = fmin(best, fmin(b, T));
    }
    return best;
}

static int integrate(tlbf_reach_r1 *R, tlbf_state *st, tlbf_reach_r1_result *res, tlbf_error *err)
{
    tlbf_sb_integrator_options io = {.accuracy = R->opt.accuracy};
    tlbf_run_limits lim = {.max_steps = R->opt.max_steps};
    tlbf_integrator *it = NULL;
    int rc = tlbf_integrator_create(R->sys, st, &io, force_cb, R, &it, err);
    if (!rc)
        rc = tlbf_integrator_set_limits(it, &lim, "reach R1 (reach.R1.max_steps)", R->opt.duration,
                                        err);
    if (!rc) rc = sample(R, st, res, err);
    double t = 0;
    while (!rc && t < R->opt.duration - 1e-12) {
        t = next_time(&R->opt, t);
        R->cb_rc = 0;
        rc = tlbf_integrator_step_to(it, t, err);
        if (rc && R->cb_rc) *err = R->cb_err;
        if (rc && rc != TLBF_EMAXITER)
            tlbf_error_prefix(err, "reach R1: integration stopped at t = %.6g s: ",
                              tlbf_state_get_time(R->sys, st));
        if (!rc) rc = sample(R, st, res, err);
    }
    if (it) tlbf_integrator_stats(it, &res->steps, &res->evaluations);
    tlbf_integrator_free(it);
    return rc;
}

int tlbf_reach_r1_run(tlbf_reach_r1 *R, const double *q0, tlbf_reach_r1_result *res,
                      tlbf_error *err)
{
    memset(res, 0, sizeof *res);
    res->first_out_of_range = res->out_of_range_coordinate = -1;
    double c0 = cpu_now();
    tlbf_state *st = NULL;
    int rc = result_alloc(R, res, err);
    /* the target must be on the hand's workspace: Newton from q0 finds it */
    if (!rc) {
        memcpy(R->qfd, q0, (size_t)R->n * sizeof *R->qfd);
        rc = tlbf_posture_project(R->ws, R->x_f, NULL, R->qfd, err);
        if (rc) tlbf_error_prefix(err, "reach R1: \"targets\"[0]: ");
    }
    if (!rc) rc = tlbf_state_create(R->sys, &st, err);
    if (!rc) rc = tlbf_state_set_q(R->sys, st, q0, err);
    if (!rc) rc = tlbf_state_assemble(R->sys, st, err);
    if (!rc) {
        memset(R->u, 0, (size_t)R->n * sizeof *R->u);
        rc = tlbf_state_set_u(R->sys, st, R->u, err);
    }
    if (!rc) rc = integrate(R, st, res, err);
    if (res->samples > 0) {
        int s = res->samples - 1;
        double e = 0, v = 0;
        for (int a = 0; a < 3; ++a)
            e = fmax(e, fabs(res->hand[3 * s + a] - R->x_f[a]));
        for (int i = 0; i < R->n; ++i)
            v = fmax(v, fabs(res->u[(size_t)R->n * s + i]));
        res->target_error = e;
        res->final_speed = v;
        double sum = 0;
        for (int i = 1; i < res->samples; ++i)
            sum += 0.5 * (res->t[i] - res->t[i - 1]) * (res->U[i] + res->U[i - 1]);
        res->action = sum;
    }
    res->null_gradient = NAN;
    if (!rc) rc = null_gradient(R, st, &res->null_gradient, err);
    tlbf_state_free(st);
    res->cpu_seconds = cpu_now() - c0;
    return rc;
}
