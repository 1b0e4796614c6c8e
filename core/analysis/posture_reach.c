/* posture_reach.c - the trajectory-based effort model, reconstruction R3 of
 * docs/prediction.md ("The trajectory model"): the discretized action (90)
 * with the criterion (91), minimized over the knots of a movement from a
 * fixed start to a hand target (tlbf_analysis.h, "the trajectory model").
 *
 * Knots q_0 (fixed) .. q_N, step h = duration / N; with l_k the muscle
 * lengths at q_k,
 *   I = h sum_{k<N} [ S(l_{k+1}) + sum_i ((l_{k+1,i} - l_{k,i}) / (h v_i))^2
 *                     + sum_j w_j ((q_{k+1,j} - q_{k,j}) / h)^2 ],
 *   S(l) = sum_i ((l_i - lo_i) / lo_i)^2,
 * lo_i = optimal fibre + tendon slack length, v_i = the maximum contraction
 * velocity in m/s (docs/prediction.md says why these readings). The end
 * condition x_h(q_N) = x_f is met by an augmented Lagrangian around GSL's
 * BFGS, then Newton re-projection puts the hand on the target exactly. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_analysis.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_multimin.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define DEFAULT_SPEED 10.0 /* optimal fibre lengths per second, when the model gives 0 */

typedef struct reach {
    tlbf_posture *ws;
    const tlbf_system *sys;
    tlbf_muscle_set *set;
    tlbf_reach_options opt;
    int n, p, r, N;
    const double *q0;
    double x_f[3];
    double *lo, *vo;       /* r */
    double *w;             /* p: speed weights on independent slots */
    double *Q;             /* (N + 1) x n */
    double *l, *A;         /* (N + 1) x r lengths, (N + 1) x r x p moment arms -(L E) */
    double *E, *J;         /* n x p, 3 x n */
    double *dl;            /* r */
    double lambda[3], rho; /* augmented Lagrangian */
    int failed;            /* some trial's paths could not be solved (F = +inf there) */
} reach;

void tlbf_reach_options_default(tlbf_reach_options *o)
{
    memset(o, 0, sizeof *o);
    o->knots = 10;
    o->duration = 1.0;
    o->max_iterations = 400;
}

void tlbf_reach_r1_options_default(tlbf_reach_r1_options *o)
{
    memset(o, 0, sizeof *o);
    o->kp = 100;
    o->kv = 20;
    o->k_U = 1;
    o->kv_posture = 20;
    o->duration = 2;
    o->output_interval = 0.01;
    o->axes = 7;
    o->accuracy = 1e-9;
    o->fd_step = 1e-6;
}

void tlbf_reach_r1_result_free(tlbf_reach_r1_result *res)
{
    if (!res) return;
    free(res->t);
    free(res->q);
    free(res->u);
    free(res->hand);
    free(res->U);
    free(res->Us);
    memset(res, 0, sizeof *res);
}

void tlbf_reach_result_free(tlbf_reach_result *res)
{
    if (!res) return;
    free(res->q);
    free(res->U);
    memset(res, 0, sizeof *res);
}

/* Knot k's full posture from the variables (independent coordinates of
 * knots 1..N, p each). */
static int knot(reach *R, const double *z, int k, tlbf_error *err)
{
    double *q = R->Q + (size_t)R->n * k;
    memcpy(q, k == 0 ? R->q0 : R->Q + (size_t)R->n * (k - 1), (size_t)R->n * sizeof *q);
    if (k > 0)
        for (int j = 0; j < R->p; ++j)
            q[tlbf_muscle_set_independent(R->set, j)] = z[(size_t)R->p * (k - 1) + j];
    tlbf_state *st = tlbf_posture_state(R->ws);
    int rc = tlbf_state_set_q(R->sys, st, q, err);
    if (!rc) rc = tlbf_state_assemble(R->sys, st, err);
    if (!rc) tlbf_state_get_q(R->sys, st, q);
    if (!rc)
        rc = tlbf_muscle_moment_arms(R->set, st, R->l + (size_t)R->r * k,
                                     R->A + (size_t)R->r * R->p * k, err);
    return rc;
}

/* I, its gradient (N x p) and the U_k (N; may be NULL) at z. */
static int action(reach *R, const double *z, double *I, double *grad, double *U, tlbf_error *err)
{
    int N = R->N, p = R->p, r = R->r, rc = 0;
    double h = R->opt.duration / N;
    for (int k = 0; !rc && k <= N; ++k)
        rc = knot(R, z, k, err);
    if (rc) return rc;
    *I = 0;
    if (grad) memset(grad, 0, (size_t)N * p * sizeof *grad);
    for (int k = 0; k < N; ++k) {
        const double *la = R->l + (size_t)r * k, *lb = la + r;
        const double *za = k ? z + (size_t)p * (k - 1) : NULL, *zb = z + (size_t)p * k;
        double Uk = 0;
        for (int i = 0; i < r; ++i) {
            double s = (lb[i] - R->lo[i]) / R->lo[i], v = (lb[i] - la[i]) / (h * R->vo[i]);
            Uk += s * s + v * v;
            /* dI/dl at knots k+1 (static and speed) and k (speed) */
            R->dl[i] = h * (2 * s / R->lo[i] + 2 * v / (h * R->vo[i]));
            double dla = -h * 2 * v / (h * R->vo[i]);
            if (!grad) continue;
            /* dl/dz = -A (the moment arms): chain into both knots' variables */
            const double *Ab = R->A + (size_t)r * p * (k + 1), *Aa = R->A + (size_t)r * p * k;
            for (int j = 0; j < p; ++j) {
                grad[(size_t)p * k + j] -= Ab[i + (size_t)r * j] * R->dl[i];
                if (k > 0) grad[(size_t)p * (k - 1) + j] -= Aa[i + (size_t)r * j] * dla;
            }
        }
        for (int j = 0; j < p; ++j) {
            if (R->w[j] == 0) continue;
            double qa = za ? za[j] : R->q0[tlbf_muscle_set_independent(R->set, j)];
            double d = (zb[j] - qa) / h;
            Uk += R->w[j] * d * d;
            if (grad) {
                grad[(size_t)p * k + j] += 2 * R->w[j] * d;
                if (k > 0) grad[(size_t)p * (k - 1) + j] -= 2 * R->w[j] * d;
            }
        }
        if (U) U[k] = Uk;
        *I += h * Uk;
    }
    return 0;
}

/* The end condition c = x_h(q_N) - x_f and its Jacobian in the last knot's
 * variables, (J_h E) (3 x p, into R->J's first 3 p entries). */
static int end_condition(reach *R, double c[3], double *JE, tlbf_error *err)
{
    double x[3];
    int rc = tlbf_posture_hand(R->ws, R->Q + (size_t)R->n * R->N, x, err);
    for (int k = 0; k < 3; ++k)
        c[k] = x[k] - R->x_f[k];
    if (rc || !JE) return rc;
    rc = tlbf_posture_hand_jacobian(R->ws, R->Q + (size_t)R->n * R->N, JE, err);
    return rc;
}

/* F = I + lambda.c + rho/2 |c|^2 and its gradient, for GSL. */
static double penalized(reach *R, const double *z, double *grad)
{
    double I, c[3], JE[3 * 64];
    tlbf_error e;
    if (action(R, z, &I, grad, NULL, &e) || end_condition(R, c, grad ? JE : NULL, &e)) {
        R->failed = 1;
        return GSL_POSINF;
    }
    double F = I;
    for (int k = 0; k < 3; ++k)
        F += R->lambda[k] * c[k] + 0.5 * R->rho * c[k] * c[k];
    if (grad)
        for (int j = 0; j < R->p; ++j)
            for (int k = 0; k < 3; ++k)
                grad[(size_t)R->p * (R->N - 1) + j] +=
                    JE[k + 3 * j] * (R->lambda[k] + R->rho * c[k]);
    return F;
}

static double gsl_f(const gsl_vector *z, void *user)
{
    return penalized(user, z->data, NULL);
}

static void gsl_df(const gsl_vector *z, void *user, gsl_vector *g)
{
    penalized(user, z->data, g->data);
}

static void gsl_fdf(const gsl_vector *z, void *user, double *f, gsl_vector *g)
{
    *f = penalized(user, z->data, g->data);
}

/* BFGS on the penalized action from z (in/out). */
static int minimize(reach *R, gsl_vector *z, int *iterations, tlbf_error *err)
{
    size_t dim = z->size;
    gsl_multimin_function_fdf fn = {gsl_f, gsl_df, gsl_fdf, dim, R};
    /* GSL's default handler aborts; a library must return instead */
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    gsl_multimin_fdfminimizer *m =
        gsl_multimin_fdfminimizer_alloc(gsl_multimin_fdfminimizer_vector_bfgs2, dim);
    if (!m) {
        gsl_set_error_handler(old);
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (BFGS)");
    }
    gsl_multimin_fdfminimizer_set(m, &fn, z, 0.01, 0.1);
    int status = GSL_CONTINUE;
    for (int it = 0; status == GSL_CONTINUE && it < R->opt.max_iterations; ++it) {
        if (gsl_multimin_fdfminimizer_iterate(m)) break; /* no progress: at the minimum */
        ++*iterations;
        status = gsl_multimin_test_gradient(m->gradient, 1e-9);
    }
    gsl_vector_memcpy(z, m->x);
    gsl_multimin_fdfminimizer_free(m);
    gsl_set_error_handler(old);
    /* a trial whose path failed was F = +inf, so the line search backed off;
     * the caller re-evaluates the point BFGS ends at */
    (void)err;
    return 0;
}

static int reach_alloc(reach *R)
{
    size_t n = (size_t)R->n, p = (size_t)R->p, r = (size_t)R->r, N = (size_t)R->N;
    R->lo = calloc(r + 1, sizeof *R->lo);
    R->vo = calloc(r + 1, sizeof *R->vo);
    R->w = calloc(p + 1, sizeof *R->w);
    R->Q = calloc((N + 1) * n, sizeof *R->Q);
    R->l = calloc((N + 1) * r + 1, sizeof *R->l);
    R->A = calloc((N + 1) * r * p + 1, sizeof *R->A);
    R->dl = calloc(r + 1, sizeof *R->dl);
    return R->lo && R->vo && R->w && R->Q && R->l && R->A && R->dl ? 0 : TLBF_ENOMEM;
}

static void reach_free(reach *R)
{
    free(R->lo);
    free(R->vo);
    free(R->w);
    free(R->Q);
    free(R->l);
    free(R->A);
    free(R->dl);
}

/* Rest lengths, reference speeds and the speed weights of the scenario. */
static int reach_setup(reach *R, tlbf_error *err)
{
    for (int i = 0; i < R->r; ++i) {
        const tlbf_muscle_desc *m = tlbf_muscle_set_desc(R->set, i);
        R->lo[i] = m->optimal_fiber_length + m->tendon_slack_length;
        double v = m->max_contraction_velocity > 0 ? m->max_contraction_velocity : DEFAULT_SPEED;
        R->vo[i] = v * m->optimal_fiber_length;
        if (!(R->lo[i] > 0) || !(R->vo[i] > 0))
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "reach: muscle '%s' has no rest length or speed (optimal fibre "
                                  "length %g m)",
                                  m->name, m->optimal_fiber_length);
    }
    for (int k = 0; k < R->opt.n_speed_terms; ++k) {
        int slot = -1;
        for (int j = 0; j < R->p; ++j)
            if (tlbf_muscle_set_independent(R->set, j) == R->opt.speed_coords[k]) slot = j;
        if (slot < 0)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "reach: speed term on coordinate %d, which is not independent",
                                  R->opt.speed_coords[k]);
        R->w[slot] = R->opt.speed_weights[k];
    }
    return 0;
}

int tlbf_reach_action(tlbf_posture *ws, const tlbf_reach_options *opt, const double *q0,
                      const double *z, double *value, double *U, double *grad, tlbf_error *err)
{
    reach R = {.ws = ws, .opt = *opt, .q0 = q0};
    R.sys = tlbf_muscle_set_system(tlbf_posture_muscle_set(ws));
    R.set = tlbf_posture_muscle_set(ws);
    R.n = tlbf_posture_n(ws), R.p = tlbf_posture_p(ws), R.r = tlbf_posture_muscles(ws);
    R.N = opt->knots;
    int rc = opt->knots >= 1 && opt->duration > 0 ? reach_alloc(&R) : TLBF_EINVAL;
    if (rc) rc = tlbf_error_set(err, rc, "reach: %d knots over %g s", opt->knots, opt->duration);
    if (!rc) rc = reach_setup(&R, err);
    if (!rc) rc = action(&R, z, value, grad, U, err);
    reach_free(&R);
    return rc;
}

/* The start guess: straight in the independent coordinates from q0 to the
 * posture Newton finds for the target from q0. */
static int start_guess(reach *R, double *z, tlbf_error *err)
{
    double *qf = malloc((size_t)R->n * sizeof *qf);
    if (!qf) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    memcpy(qf, R->q0, (size_t)R->n * sizeof *qf);
    int rc = tlbf_posture_project(R->ws, R->x_f, NULL, qf, err);
    if (rc) tlbf_error_prefix(err, "reach: target: ");
    for (int k = 1; !rc && k <= R->N; ++k)
        for (int j = 0; j < R->p; ++j) {
            int c = tlbf_muscle_set_independent(R->set, j);
            z[(size_t)R->p * (k - 1) + j] = R->q0[c] + (qf[c] - R->q0[c]) * k / R->N;
        }
    free(qf);
    return rc;
}

/* Augmented Lagrangian rounds until the hand is within 1e-8 m, then Newton
 * puts the last knot on the target. */
static int solve_rounds(reach *R, gsl_vector *z, tlbf_reach_result *res, tlbf_error *err)
{
    double prev = INFINITY;
    R->rho = 1e3;
    int rc = 0;
    for (int round = 0; !rc && round < 30; ++round) {
        rc = minimize(R, z, &res->iterations, err);
        double c[3], I;
        if (!rc) rc = action(R, z->data, &I, NULL, NULL, err);
        if (!rc) rc = end_condition(R, c, NULL, err);
        if (rc) break;
        ++res->rounds;
        double dist = fmax(fabs(c[0]), fmax(fabs(c[1]), fabs(c[2])));
        if (dist < 1e-8) break;
        for (int k = 0; k < 3; ++k)
            R->lambda[k] += R->rho * c[k];
        if (dist > 0.25 * prev) R->rho *= 10;
        prev = dist;
    }
    if (rc) return rc;
    double *qN = R->Q + (size_t)R->n * R->N;
    rc = tlbf_posture_project(R->ws, R->x_f, NULL, qN, err);
    for (int j = 0; !rc && j < R->p; ++j)
        z->data[(size_t)R->p * (R->N - 1) + j] = qN[tlbf_muscle_set_independent(R->set, j)];
    return rc;
}

int tlbf_reach_solve(tlbf_posture *ws, const tlbf_reach_options *opt, const double *q0,
                     const double x_f[3], tlbf_reach_result *res, tlbf_error *err)
{
    memset(res, 0, sizeof *res);
    reach R = {.ws = ws, .opt = *opt, .q0 = q0};
    R.set = tlbf_posture_muscle_set(ws);
    R.sys = tlbf_muscle_set_system(R.set);
    R.n = tlbf_posture_n(ws), R.p = tlbf_posture_p(ws), R.r = tlbf_posture_muscles(ws);
    R.N = opt->knots;
    memcpy(R.x_f, x_f, sizeof R.x_f);
    if (opt->knots < 1 || !(opt->duration > 0) || R.p > 64)
        return tlbf_error_set(err, TLBF_EINVAL, "reach: %d knots over %g s, %d coordinates",
                              opt->knots, opt->duration, R.p);
    int rc = reach_alloc(&R) ? tlbf_error_set(err, TLBF_ENOMEM, "out of memory") : 0;
    gsl_vector *z = rc ? NULL : gsl_vector_alloc((size_t)R.N * R.p);
    if (!rc && !z) rc = tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    if (!rc) rc = reach_setup(&R, err);
    if (!rc) rc = start_guess(&R, z->data, err);
    if (!rc) rc = solve_rounds(&R, z, res, err);
    res->knots = R.N;
    res->n = R.n;
    res->q = calloc((size_t)(R.N + 1) * R.n, sizeof *res->q);
    res->U = calloc((size_t)R.N, sizeof *res->U);
    if (!rc && (!res->q || !res->U)) rc = tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    if (!rc) rc = action(&R, z->data, &res->action, NULL, res->U, err);
    double c[3] = {NAN, NAN, NAN};
    if (!rc) rc = end_condition(&R, c, NULL, err);
    if (!rc) {
        memcpy(res->q, R.Q, (size_t)(R.N + 1) * R.n * sizeof *res->q);
        res->target_error = fmax(fabs(c[0]), fmax(fabs(c[1]), fabs(c[2])));
    }
    if (z) gsl_vector_free(z);
    reach_free(&R);
    return rc;
}

/* R1's samples at R3's knot times (the last one projected onto x_f), as R3's
 * variables z, so that tlbf_reach_action prices R1's movement as R3's. */
int tlbf_reach_r1_action_on_knots(tlbf_posture *ws, const tlbf_reach_options *opt,
                                  const tlbf_reach_r1_result *r1, const double x_f[3],
                                  double *value, double *moved, tlbf_error *err)
{
    int N = opt->knots, n = tlbf_posture_n(ws), p = tlbf_posture_p(ws);
    tlbf_muscle_set *set = tlbf_posture_muscle_set(ws);
    double T = opt->duration, tol = 1e-9 * fmax(1.0, T);
    if (N < 1 || r1->samples < 2 || fabs(r1->t[r1->samples - 1] - T) > tol)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "reach: R1 ran %g s and R3's %d knots span %g s: not the same "
                              "problem, so their actions are not compared",
                              r1->samples > 0 ? r1->t[r1->samples - 1] : 0.0, N, T);
    double *z = malloc(((size_t)N * p + (size_t)n) * sizeof *z), *qN = z ? z + (size_t)N * p : NULL;
    if (!z) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    int rc = 0, s = 0;
    for (int k = 1; !rc && k <= N; ++k) {
        double tk = T * k / N;
        while (s < r1->samples && r1->t[s] < tk - tol)
            ++s;
        if (s == r1->samples || fabs(r1->t[s] - tk) > tol) {
            rc = tlbf_error_set(err, TLBF_EINVAL, "reach: R1 has no sample at R3's knot t = %g s",
                                tk);
            break;
        }
        const double *q = r1->q + (size_t)n * s;
        if (k == N) {
            memcpy(qN, q, (size_t)n * sizeof *qN);
            rc = tlbf_posture_project(ws, x_f, NULL, qN, err);
            double d = 0;
            for (int i = 0; i < n; ++i)
                d = fmax(d, fabs(qN[i] - q[i]));
            if (moved) *moved = d;
            q = qN;
        }
        for (int j = 0; j < p; ++j)
            z[(size_t)p * (k - 1) + j] = q[tlbf_muscle_set_independent(set, j)];
    }
    if (!rc) rc = tlbf_reach_action(ws, opt, r1->q, z, value, NULL, NULL, err);
    free(z);
    return rc;
}
