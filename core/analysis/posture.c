/* posture.c - the self-motion manifold of a hand point and the static effort
 * on it (tlbf_analysis.h, "posture prediction"; docs/prediction.md).
 *
 * Postures are full system coordinate vectors q (n); only the independent
 * coordinates are ever changed, the dependents are re-assembled from the
 * couplings, so every posture lies on the constraint manifold. Newton steps
 * use the SVD pseudo-inverse of the hand Jacobian along the constraint
 * manifold, J_h E (3 x p), with one more row when the family parameter is
 * held: minimum-norm corrections, and the null space for free. */
#include "tlbf_analysis.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#define ROWS_MAX 4 /* hand (3) + the held parameter */

struct tlbf_posture {
    const tlbf_system *sys;
    tlbf_posture_options opt;
    int *reserves;
    tlbf_muscle_set *set;
    tlbf_effort *effort;
    tlbf_state *st;
    int n, p, r, nb;
    int *ind;                       /* p independent system indices */
    int *is_reserve;                /* per independent coordinate */
    double *E;                      /* n x p */
    double *J;                      /* 3 x n, and the swivel points' Jacobians after it */
    double *A;                      /* ROWS_MAX x p, the Newton matrix */
    double *S, *U, *VT, *superb;    /* its SVD */
    double *dq;                     /* p */
    double *q_try;                  /* n */
    double *q_best;                 /* n */
    double *tau_load, *a, *G, *rhs; /* n, r, p x n, p */
    double *range_lo, *range_hi;    /* n */
    double *zeros;                  /* n */
};

static const char *const status_names[TLBF_POSTURE_N_STATUS] = {
    "ok",           "bounds_active", "infeasible",  "joint_limit",
    "off_manifold", "unreachable",   "path_failed", "qp_failed"};

const char *tlbf_posture_status_name(tlbf_posture_status s)
{
    return (int)s >= 0 && (int)s < TLBF_POSTURE_N_STATUS ? status_names[s] : "unknown";
}

void tlbf_posture_options_default(tlbf_posture_options *o)
{
    memset(o, 0, sizeof *o);
    o->hand_body = -1;
    o->parameter.type = TLBF_POSTURE_PARAM_COORDINATE;
    o->parameter.coordinate = -1;
    o->engine = TLBF_PATHS_ANALYTIC;
    tlbf_effort_options_default(&o->effort);
    o->tol_position = 1e-12;
    o->max_newton = 60;
    o->min_step = 1e-9;
}

int tlbf_posture_hand_load(const tlbf_system *sys, tlbf_state *st, int body,
                           const double station[3], double load_kg, double *tau_load,
                           tlbf_error *err)
{
    int n = tlbf_system_n(sys);
    const double *gravity = tlbf_system_desc(sys)->gravity;
    if (!isfinite(load_kg) || load_kg < 0)
        return tlbf_error_set(err, TLBF_EINVAL, "hand load %g kg: must be finite and >= 0",
                              load_kg);
    double *J = malloc(3 * (size_t)(n > 0 ? n : 1) * sizeof *J);
    if (!J) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (hand Jacobian)");
    int rc = tlbf_station_jacobian(sys, st, body, station, J, NULL, err);
    for (int i = 0; !rc && i < n; ++i) {
        /* J^T (m g0 e_up) with m g0 e_up = -m gravity */
        tau_load[i] = 0;
        for (int k = 0; k < 3; ++k)
            tau_load[i] -= J[3 * (size_t)i + k] * load_kg * gravity[k];
    }
    free(J);
    return rc;
}

static int alloc_buffers(tlbf_posture *ws)
{
    size_t n = (size_t)ws->n, p = (size_t)(ws->p > 0 ? ws->p : 1), r = (size_t)ws->r;
    ws->ind = calloc(p, sizeof *ws->ind);
    ws->is_reserve = calloc(p, sizeof *ws->is_reserve);
    ws->E = calloc(n * p, sizeof *ws->E);
    ws->J = calloc(9 * n, sizeof *ws->J);
    ws->A = calloc(ROWS_MAX * p, sizeof *ws->A);
    ws->S = calloc(ROWS_MAX + p, sizeof *ws->S);
    ws->U = calloc(ROWS_MAX * ROWS_MAX, sizeof *ws->U);
    ws->VT = calloc(p * p, sizeof *ws->VT);
    ws->superb = calloc(ROWS_MAX + p, sizeof *ws->superb);
    ws->dq = calloc(p, sizeof *ws->dq);
    ws->q_try = calloc(n, sizeof *ws->q_try);
    ws->q_best = calloc(n, sizeof *ws->q_best);
    ws->tau_load = calloc(n, sizeof *ws->tau_load);
    ws->a = calloc(r ? r : 1, sizeof *ws->a);
    ws->G = calloc(p * n, sizeof *ws->G);
    ws->rhs = calloc(p, sizeof *ws->rhs);
    ws->range_lo = calloc(n, sizeof *ws->range_lo);
    ws->range_hi = calloc(n, sizeof *ws->range_hi);
    ws->zeros = calloc(n, sizeof *ws->zeros);
    return ws->ind && ws->is_reserve && ws->E && ws->J && ws->A && ws->S && ws->U && ws->VT &&
            ws->superb && ws->dq && ws->q_try && ws->q_best && ws->tau_load && ws->a && ws->G &&
            ws->rhs && ws->range_lo && ws->range_hi && ws->zeros
        ? 0
        : TLBF_ENOMEM;
}

static int independent_slot(const tlbf_posture *ws, int sys_index)
{
    for (int k = 0; k < ws->p; ++k)
        if (ws->ind[k] == sys_index) return k;
    return -1;
}

static int check_options(const tlbf_posture *ws, tlbf_error *err)
{
    const tlbf_posture_options *o = &ws->opt;
    if (o->hand_body <= 0 || o->hand_body >= ws->nb)
        return tlbf_error_set(err, TLBF_EINVAL, "hand body %d: no such body (the model has %d)",
                              o->hand_body, ws->nb - 1);
    if (o->parameter.type == TLBF_POSTURE_PARAM_COORDINATE) {
        int c = o->parameter.coordinate;
        if (c >= 0 && independent_slot(ws, c) < 0)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "parameter coordinate '%s' is not an independent coordinate "
                                  "(it is locked or follows a coupling)",
                                  c < ws->n ? tlbf_system_coordinate_name(ws->sys, c) : "?");
    } else {
        int b1 = o->parameter.shoulder_body, b2 = o->parameter.elbow_body;
        if (b1 <= 0 || b1 >= ws->nb || b2 <= 0 || b2 >= ws->nb)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "swivel parameter: shoulder or elbow body "
                                  "out of range");
    }
    for (int k = 0; k < o->n_reserves; ++k) {
        int c = o->reserves[k], slot = independent_slot(ws, c);
        if (slot < 0)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "reserve on coordinate %d: not an independent coordinate", c);
        ws->is_reserve[slot] = 1;
    }
    return 0;
}

static void fill_ranges(tlbf_posture *ws)
{
    const tlbf_model_desc *d = tlbf_system_desc(ws->sys);
    for (int i = 0; i < ws->n; ++i) {
        const tlbf_coordinate_desc *c = &d->coords[tlbf_system_coordinate_desc(ws->sys, i)];
        ws->range_lo[i] = c->range[0];
        ws->range_hi[i] = c->range[1];
    }
}

int tlbf_posture_create(const tlbf_system *sys, const tlbf_posture_options *opt, tlbf_posture **out,
                        tlbf_error *err)
{
    *out = NULL;
    tlbf_posture *ws = calloc(1, sizeof *ws);
    if (!ws) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (posture workspace)");
    ws->sys = sys;
    ws->opt = *opt;
    if (ws->opt.tol_position <= 0) ws->opt.tol_position = 1e-12;
    if (ws->opt.max_newton <= 0) ws->opt.max_newton = 60;
    if (ws->opt.min_step <= 0) ws->opt.min_step = 1e-9;
    ws->opt.effort.speed_scale = 0.0;
    ws->n = tlbf_system_n(sys);
    ws->nb = tlbf_system_desc(sys)->n_bodies;
    int rc = tlbf_muscle_set_create(sys, opt->engine, &ws->set, err);
    if (!rc) rc = tlbf_effort_create(ws->set, &ws->opt.effort, &ws->effort, err);
    if (!rc) rc = tlbf_state_create(sys, &ws->st, err);
    if (!rc) {
        ws->p = tlbf_muscle_set_n_independent(ws->set);
        ws->r = tlbf_muscle_set_count(ws->set);
        rc = alloc_buffers(ws);
        if (rc) tlbf_error_set(err, rc, "out of memory (posture workspace)");
    }
    if (!rc && opt->n_reserves > 0) {
        ws->reserves = malloc((size_t)opt->n_reserves * sizeof *ws->reserves);
        if (!ws->reserves)
            rc = tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
        else
            memcpy(ws->reserves, opt->reserves, (size_t)opt->n_reserves * sizeof *ws->reserves);
        ws->opt.reserves = ws->reserves;
    }
    if (!rc) {
        for (int k = 0; k < ws->p; ++k)
            ws->ind[k] = tlbf_muscle_set_independent(ws->set, k);
        fill_ranges(ws);
        rc = check_options(ws, err);
    }
    if (rc) {
        tlbf_posture_free(ws);
        return rc;
    }
    *out = ws;
    return 0;
}

void tlbf_posture_free(tlbf_posture *ws)
{
    if (!ws) return;
    tlbf_effort_free(ws->effort);
    tlbf_muscle_set_free(ws->set);
    tlbf_state_free(ws->st);
    free(ws->reserves);
    free(ws->ind);
    free(ws->is_reserve);
    free(ws->E);
    free(ws->J);
    free(ws->A);
    free(ws->S);
    free(ws->U);
    free(ws->VT);
    free(ws->superb);
    free(ws->dq);
    free(ws->q_try);
    free(ws->q_best);
    free(ws->tau_load);
    free(ws->a);
    free(ws->G);
    free(ws->rhs);
    free(ws->range_lo);
    free(ws->range_hi);
    free(ws->zeros);
    free(ws);
}

int tlbf_posture_n(const tlbf_posture *ws)
{
    return ws->n;
}
int tlbf_posture_p(const tlbf_posture *ws)
{
    return ws->p;
}
int tlbf_posture_muscles(const tlbf_posture *ws)
{
    return ws->r;
}
tlbf_state *tlbf_posture_state(tlbf_posture *ws)
{
    return ws->st;
}
tlbf_muscle_set *tlbf_posture_muscle_set(tlbf_posture *ws)
{
    return ws->set;
}

/* Put q's independent entries into the state, assemble the dependents and
 * copy them back into q, so q is always a posture on the constraints. */
static int set_posture(tlbf_posture *ws, double *q, tlbf_error *err)
{
    int rc = tlbf_state_set_q(ws->sys, ws->st, q, err);
    if (!rc) rc = tlbf_state_assemble(ws->sys, ws->st, err);
    if (!rc) tlbf_state_get_q(ws->sys, ws->st, q);
    return rc;
}

static int hand_at_state(tlbf_posture *ws, double x[3], tlbf_error *err)
{
    return tlbf_station_position(ws->sys, ws->st, ws->opt.hand_body, ws->opt.hand_station, x, err);
}

int tlbf_posture_hand(tlbf_posture *ws, const double *q, double x[3], tlbf_error *err)
{
    memcpy(ws->q_try, q, (size_t)ws->n * sizeof *q);
    int rc = set_posture(ws, ws->q_try, err);
    return rc ? rc : hand_at_state(ws, x, err);
}

/* The swivel angle of points s (shoulder), e (elbow), h (hand); gravity
 * gives the zero direction. Returns NaN when the axis is along gravity. */
static double swivel_angle(const double *gravity, const double s[3], const double e[3],
                           const double h[3])
{
    double n[3], v[3], u[3], w[3];
    double ln = 0, lg = 0, dn = 0, vn = 0, lu = 0;
    for (int k = 0; k < 3; ++k) {
        n[k] = h[k] - s[k];
        ln += n[k] * n[k];
        lg += gravity[k] * gravity[k];
    }
    ln = sqrt(ln);
    lg = sqrt(lg);
    if (ln == 0 || lg == 0) return NAN;
    for (int k = 0; k < 3; ++k) {
        n[k] /= ln;
        dn += gravity[k] / lg * n[k];
        vn += (e[k] - s[k]) * n[k];
    }
    for (int k = 0; k < 3; ++k) {
        u[k] = gravity[k] / lg - dn * n[k];
        v[k] = e[k] - s[k] - vn * n[k];
        lu += u[k] * u[k];
    }
    lu = sqrt(lu);
    if (lu < 1e-9) return NAN;
    for (int k = 0; k < 3; ++k)
        u[k] /= lu;
    w[0] = n[1] * u[2] - n[2] * u[1];
    w[1] = n[2] * u[0] - n[0] * u[2];
    w[2] = n[0] * u[1] - n[1] * u[0];
    double vu = 0, vw = 0;
    for (int k = 0; k < 3; ++k) {
        vu += v[k] * u[k];
        vw += v[k] * w[k];
    }
    return atan2(vw, vu);
}

static int swivel_points(tlbf_posture *ws, double pts[9], tlbf_error *err)
{
    const tlbf_posture_parameter *pa = &ws->opt.parameter;
    int rc =
        tlbf_station_position(ws->sys, ws->st, pa->shoulder_body, pa->shoulder_station, pts, err);
    if (!rc)
        rc =
            tlbf_station_position(ws->sys, ws->st, pa->elbow_body, pa->elbow_station, pts + 3, err);
    if (!rc) rc = hand_at_state(ws, pts + 6, err);
    return rc;
}

static int parameter_at_state(tlbf_posture *ws, const double *q, double *value, tlbf_error *err)
{
    const tlbf_posture_parameter *pa = &ws->opt.parameter;
    if (pa->type == TLBF_POSTURE_PARAM_COORDINATE) {
        *value = pa->coordinate >= 0 ? q[pa->coordinate] : NAN;
        return 0;
    }
    double pts[9];
    int rc = swivel_points(ws, pts, err);
    if (rc) return rc;
    *value = swivel_angle(tlbf_system_desc(ws->sys)->gravity, pts, pts + 3, pts + 6);
    if (!isfinite(*value))
        return tlbf_error_set(err, TLBF_ENUMERIC,
                              "swivel angle undefined: the shoulder-hand axis is along gravity "
                              "or the hand is at the shoulder");
    return 0;
}

int tlbf_posture_parameter_value(tlbf_posture *ws, const double *q, double *value, tlbf_error *err)
{
    memcpy(ws->q_try, q, (size_t)ws->n * sizeof *q);
    int rc = set_posture(ws, ws->q_try, err);
    return rc ? rc : parameter_at_state(ws, ws->q_try, value, err);
}

/* Row of d(swivel)/d(q_ind) into A (leading dimension lda): the geometric
 * gradient with respect to the three points by central differences (pure
 * geometry, no system call: it only steers Newton, the residual is exact),
 * chained with the points' station Jacobians and E. */
static int swivel_row(tlbf_posture *ws, double *A, int lda, tlbf_error *err)
{
    const tlbf_posture_parameter *pa = &ws->opt.parameter;
    const double *gravity = tlbf_system_desc(ws->sys)->gravity;
    double pts[9], grad[9];
    int rc = swivel_points(ws, pts, err);
    for (int k = 0; !rc && k < 9; ++k) {
        double save = pts[k], h = 1e-7;
        pts[k] = save + h;
        double fp = swivel_angle(gravity, pts, pts + 3, pts + 6);
        pts[k] = save - h;
        double fm = swivel_angle(gravity, pts, pts + 3, pts + 6);
        pts[k] = save;
        double df = fp - fm;
        if (df > M_PI) df -= 2 * M_PI;
        if (df < -M_PI) df += 2 * M_PI;
        grad[k] = df / (2 * h);
    }
    const int bodies[3] = {pa->shoulder_body, pa->elbow_body, ws->opt.hand_body};
    const double *stations[3] = {pa->shoulder_station, pa->elbow_station, ws->opt.hand_station};
    double *Jp = ws->J + 3 * (size_t)ws->n;
    for (int j = 0; j < ws->p; ++j)
        A[3 + lda * j] = 0;
    for (int b = 0; !rc && b < 3; ++b) {
        rc = tlbf_station_jacobian(ws->sys, ws->st, bodies[b], stations[b], Jp, NULL, err);
        for (int j = 0; !rc && j < ws->p; ++j)
            for (int i = 0; i < ws->n; ++i) {
                double e = ws->E[i + (size_t)ws->n * j];
                if (e == 0) continue;
                for (int k = 0; k < 3; ++k)
                    A[3 + lda * j] += grad[3 * b + k] * Jp[3 * (size_t)i + k] * e;
            }
    }
    return rc;
}

/* A (rows x p, leading dimension ROWS_MAX) = [J_h E; parameter row]. */
static int newton_matrix(tlbf_posture *ws, int hold, tlbf_error *err)
{
    int n = ws->n, p = ws->p;
    int rc = tlbf_muscle_set_constraint_basis(ws->set, ws->st, ws->E, err);
    if (!rc)
        rc = tlbf_station_jacobian(ws->sys, ws->st, ws->opt.hand_body, ws->opt.hand_station, ws->J,
                                   NULL, err);
    if (rc) return rc;
    for (int j = 0; j < p; ++j)
        for (int k = 0; k < 3; ++k) {
            double s = 0;
            for (int i = 0; i < n; ++i)
                s += ws->J[3 * (size_t)i + k] * ws->E[i + (size_t)n * j];
            ws->A[k + ROWS_MAX * j] = s;
        }
    if (!hold) return 0;
    if (ws->opt.parameter.type == TLBF_POSTURE_PARAM_COORDINATE) {
        for (int j = 0; j < p; ++j)
            ws->A[3 + ROWS_MAX * j] = ws->ind[j] == ws->opt.parameter.coordinate ? 1.0 : 0.0;
        return 0;
    }
    return swivel_row(ws, ws->A, ROWS_MAX, err);
}

int tlbf_posture_hand_jacobian(tlbf_posture *ws, const double *q, double *JE, tlbf_error *err)
{
    memcpy(ws->q_try, q, (size_t)ws->n * sizeof *q);
    int rc = set_posture(ws, ws->q_try, err);
    if (!rc) rc = newton_matrix(ws, 0, err);
    for (int j = 0; !rc && j < ws->p; ++j)
        for (int k = 0; k < 3; ++k) JE[k + 3 * j] = ws->A[k + ROWS_MAX * j];
    return rc;
}

/* SVD of A (rows x p) into S, U, VT; returns the numerical rank. */
static int svd_rank(tlbf_posture *ws, int rows, int *rank, tlbf_error *err)
{
    int p = ws->p;
    double Acopy[ROWS_MAX * 64];
    double *M = p <= 64 ? Acopy : NULL;
    if (!M) return tlbf_error_set(err, TLBF_EUNSUPPORTED, "more than 64 independent coordinates");
    for (int j = 0; j < p; ++j)
        for (int i = 0; i < rows; ++i)
            M[i + rows * j] = ws->A[i + ROWS_MAX * j];
    lapack_int info = LAPACKE_dgesvd(LAPACK_COL_MAJOR, 'A', 'A', rows, p, M, rows, ws->S, ws->U,
                                     rows, ws->VT, p, ws->superb);
    if (info != 0) return tlbf_error_set(err, TLBF_ENUMERIC, "SVD of the hand Jacobian failed");
    int mn = rows < p ? rows : p, rk = 0;
    for (int i = 0; i < mn; ++i)
        if (ws->S[i] > 1e-10 * ws->S[0]) ++rk;
    *rank = rk;
    return 0;
}

/* dq = -A^+ res (minimum norm) for the first `rank` singular values. */
static void pinv_step(tlbf_posture *ws, int rows, int rank, const double *res)
{
    int p = ws->p;
    for (int j = 0; j < p; ++j)
        ws->dq[j] = 0;
    for (int s = 0; s < rank; ++s) {
        double c = 0;
        for (int i = 0; i < rows; ++i)
            c += ws->U[i + rows * s] * res[i];
        c /= ws->S[s];
        for (int j = 0; j < p; ++j)
            ws->dq[j] -= ws->VT[s + (size_t)p * j] * c;
    }
}

static double wrap_angle(double a)
{
    return a - 2 * M_PI * floor((a + M_PI) / (2 * M_PI));
}

/* Residual [x_h - x_o; parameter - held] at the state; returns its max norm
 * over the hand rows in *dist. */
static int residual(tlbf_posture *ws, const double target[3], const double *held, double *q,
                    double res[ROWS_MAX], double *dist, tlbf_error *err)
{
    double x[3];
    int rc = hand_at_state(ws, x, err);
    if (rc) return rc;
    *dist = 0;
    for (int k = 0; k < 3; ++k) {
        res[k] = x[k] - target[k];
        if (fabs(res[k]) > *dist) *dist = fabs(res[k]);
    }
    if (held) {
        double v;
        rc = parameter_at_state(ws, q, &v, err);
        if (rc) return rc;
        res[3] =
            ws->opt.parameter.type == TLBF_POSTURE_PARAM_SWIVEL ? wrap_angle(v - *held) : v - *held;
    }
    return 0;
}

int tlbf_posture_project(tlbf_posture *ws, const double target[3], const double *held, double *q,
                         tlbf_error *err)
{
    int rows = held ? 4 : 3, rank = 0, rank_hand = 0;
    double res[ROWS_MAX] = {0}, dist = INFINITY, best = INFINITY;
    int rc = set_posture(ws, q, err);
    if (!rc) rc = residual(ws, target, held, q, res, &dist, err);
    for (int it = 0; !rc && it < ws->opt.max_newton; ++it) {
        double pres = held ? fabs(res[3]) : 0;
        if (dist < best) best = dist;
        if (dist <= ws->opt.tol_position && pres <= 1e-12) return 0;
        rc = newton_matrix(ws, held != NULL, err);
        if (!rc && held) rc = svd_rank(ws, 3, &rank_hand, err);
        if (!rc) rc = svd_rank(ws, rows, &rank, err);
        if (rc) break;
        if (held && rank <= rank_hand)
            return tlbf_error_set(err, TLBF_ERANK,
                                  "the family parameter does not move along the self-motion "
                                  "manifold here: choose another parameter");
        pinv_step(ws, rows, rank, res);
        double big = 0;
        for (int j = 0; j < ws->p; ++j)
            if (fabs(ws->dq[j]) > big) big = fabs(ws->dq[j]);
        double scale = big > 0.3 ? 0.3 / big : 1.0; /* damped: stay in Newton's basin */
        for (int j = 0; j < ws->p; ++j)
            q[ws->ind[j]] += scale * ws->dq[j];
        rc = set_posture(ws, q, err);
        if (!rc) rc = residual(ws, target, held, q, res, &dist, err);
    }
    if (rc) return rc;
    if (dist <= ws->opt.tol_position && (!held || fabs(res[3]) <= 1e-12)) return 0;
    if (dist < best) best = dist;
    return tlbf_error_set(err, TLBF_EDIVERGED,
                          "the hand cannot be put on the target (%.6g, %.6g, %.6g) m%s: Newton "
                          "got no closer than %.3g m in %d steps",
                          target[0], target[1], target[2],
                          held ? " with the family parameter held" : "", best, ws->opt.max_newton);
}

int tlbf_posture_within_limits(const tlbf_posture *ws, const double *q, int *which)
{
    for (int i = 0; i < ws->n; ++i) {
        if (q[i] < ws->range_lo[i] - 1e-12 || q[i] > ws->range_hi[i] + 1e-12) {
            if (which) *which = i;
            return 0;
        }
    }
    return 1;
}

static int reserve_qp(tlbf_posture *ws, double *a, tlbf_effort_result *res, tlbf_error *err)
{
    int n = ws->n, m = 0;
    double *g = ws->q_best; /* scratch: g + tau_load (n) */
    int rc = tlbf_gravity(ws->sys, ws->st, g, err);
    if (!rc) rc = tlbf_muscle_set_constraint_basis(ws->set, ws->st, ws->E, err);
    if (rc) return rc;
    for (int j = 0; j < ws->p; ++j) {
        if (ws->is_reserve[j]) continue;
        double s = 0;
        for (int i = 0; i < n; ++i) {
            double e = ws->E[i + (size_t)n * j];
            s += e * (g[i] + ws->tau_load[i]);
        }
        for (int i = 0; i < n; ++i)
            ws->G[m + (size_t)ws->p * i] = ws->E[i + (size_t)n * j];
        ws->rhs[m++] = s;
    }
    return tlbf_activation_qp(ws->effort, ws->st, m, ws->G, ws->p, ws->rhs, a, NULL, res, err);
}

int tlbf_posture_effort(tlbf_posture *ws, const double *q, double load_kg, double *a,
                        tlbf_effort_result *res, tlbf_posture_status *status, tlbf_error *err)
{
    memset(res, 0, sizeof *res);
    res->U = NAN;
    memcpy(ws->q_try, q, (size_t)ws->n * sizeof *q);
    int rc = set_posture(ws, ws->q_try, err);
    if (!rc) rc = tlbf_state_set_u(ws->sys, ws->st, ws->zeros, err); /* statics */
    if (!rc)
        rc = tlbf_posture_hand_load(ws->sys, ws->st, ws->opt.hand_body, ws->opt.hand_station,
                                    load_kg, ws->tau_load, err);
    if (rc) {
        *status = TLBF_POSTURE_QP_FAILED;
        return rc;
    }
    double *act = a ? a : ws->a;
    rc = ws->opt.n_reserves > 0
        ? reserve_qp(ws, act, res, err)
        : tlbf_effort_static(ws->effort, ws->st, ws->tau_load, act, res, err);
    if (rc == TLBF_EINFEASIBLE || (!rc && !res->feasible)) {
        res->U = INFINITY;
        *status = TLBF_POSTURE_INFEASIBLE;
        return 0;
    }
    if (rc) {
        int path_failed = 0;
        for (int i = 0; i < ws->r; ++i)
            if (!tlbf_muscle_path_solved(ws->set, i)) path_failed = 1;
        *status = path_failed ? TLBF_POSTURE_PATH_FAILED : TLBF_POSTURE_QP_FAILED;
        return rc;
    }
    *status = res->bounds_active ? TLBF_POSTURE_BOUNDS_ACTIVE : TLBF_POSTURE_OK;
    return 0;
}

/* Sample k of the family from q (its neighbour; updated when found). */
static int trace_sample(tlbf_posture *ws, const double target[3], double phi, double *q,
                        double *row, tlbf_posture_status *status, tlbf_error *err)
{
    int n = ws->n;
    tlbf_error e;
    memcpy(row, q, (size_t)n * sizeof *q);
    int rc = tlbf_posture_project(ws, target, &phi, row, &e);
    if (rc == TLBF_EDIVERGED || rc == TLBF_ERANK) {
        for (int i = 0; i < n; ++i)
            row[i] = NAN;
        *status = TLBF_POSTURE_OFF_MANIFOLD;
        return 0;
    }
    if (rc) return *err = e, rc;
    memcpy(q, row, (size_t)n * sizeof *q);
    *status =
        tlbf_posture_within_limits(ws, row, NULL) ? TLBF_POSTURE_OK : TLBF_POSTURE_JOINT_LIMIT;
    return 0;
}

int tlbf_posture_trace(tlbf_posture *ws, const double target[3], double lo, double hi, int K,
                       const double *q_start, double *Q, tlbf_posture_status *status,
                       tlbf_error *err)
{
    if (K < 2 || !(lo < hi))
        return tlbf_error_set(err, TLBF_EINVAL, "family: %d samples over [%g, %g]", K, lo, hi);
    int n = ws->n;
    double phi0, *q = malloc((size_t)n * sizeof *q);
    if (!q) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    int rc = tlbf_posture_parameter_value(ws, q_start, &phi0, err);
    int k0 = rc ? 0 : (int)floor((phi0 - lo) / (hi - lo) * (K - 1) + 0.5);
    k0 = k0 < 0 ? 0 : k0 > K - 1 ? K - 1 : k0;
    memcpy(q, q_start, (size_t)n * sizeof *q);
    for (int k = k0; !rc && k < K; ++k)
        rc = trace_sample(ws, target, (lo * (K - 1 - k) + hi * k) / (K - 1), q, Q + (size_t)n * k,
                          &status[k], err);
    memcpy(q, q_start, (size_t)n * sizeof *q);
    for (int k = k0 - 1; !rc && k >= 0; --k)
        rc = trace_sample(ws, target, (lo * (K - 1 - k) + hi * k) / (K - 1), q, Q + (size_t)n * k,
                          &status[k], err);
    free(q);
    return rc;
}

/* ------------------------------------------------------ the manifold search */

#define MAX_EVALUATIONS 4000
#define REFINE_STEP 1e-4 /* central-difference step of the final Newton steps (rad) */

typedef struct search {
    tlbf_posture *ws;
    const double *target;
    double load;
    int d;          /* manifold dimension */
    double *N;      /* p x d null-space basis at the centre */
    double *centre; /* n */
    double *trial;  /* n */
    int evaluations;
} search;

/* Null-space basis of J_h E at q into s->N; returns the dimension. */
static int null_basis(search *s, double *q, int *d, tlbf_error *err)
{
    tlbf_posture *ws = s->ws;
    int rank = 0;
    int rc = set_posture(ws, q, err);
    if (!rc) rc = newton_matrix(ws, 0, err);
    if (!rc) rc = svd_rank(ws, 3, &rank, err);
    if (rc) return rc;
    *d = ws->p - rank;
    for (int k = 0; k < *d; ++k)
        for (int j = 0; j < ws->p; ++j)
            s->N[j + (size_t)ws->p * k] = ws->VT[(rank + k) + (size_t)ws->p * j];
    return 0;
}

/* U at centre + N c, re-projected; +inf when the trial leaves the manifold
 * or the limits or has no finite effort (such trials are never taken). */
static double trial_effort(search *s, const double *c)
{
    tlbf_posture *ws = s->ws;
    tlbf_error e;
    memcpy(s->trial, s->centre, (size_t)ws->n * sizeof *s->trial);
    for (int j = 0; j < ws->p; ++j) {
        double step = 0;
        for (int k = 0; k < s->d; ++k)
            step += s->N[j + (size_t)ws->p * k] * c[k];
        s->trial[ws->ind[j]] += step;
    }
    if (tlbf_posture_project(ws, s->target, NULL, s->trial, &e)) return INFINITY;
    if (!tlbf_posture_within_limits(ws, s->trial, NULL)) return INFINITY;
    tlbf_effort_result res;
    tlbf_posture_status st;
    ++s->evaluations;
    if (tlbf_posture_effort(ws, s->trial, s->load, NULL, &res, &st, &e)) return INFINITY;
    return st == TLBF_POSTURE_OK || st == TLBF_POSTURE_BOUNDS_ACTIVE ? res.U : INFINITY;
}

/* Compass search: the first of +-step along each basis vector that lowers U
 * is taken; when none does, the step halves. */
static int compass(search *s, double step0, double *U, tlbf_error *err)
{
    tlbf_posture *ws = s->ws;
    double step = step0, c[64];
    while (step >= ws->opt.min_step && s->evaluations < MAX_EVALUATIONS) {
        int rc = null_basis(s, s->centre, &s->d, err);
        if (rc) return rc;
        if (s->d == 0) return 0; /* the target fixes the posture */
        int moved = 0;
        for (int k = 0; k < s->d && !moved; ++k)
            for (int sign = -1; sign <= 1 && !moved; sign += 2) {
                memset(c, 0, (size_t)s->d * sizeof *c);
                c[k] = sign * step;
                double u = trial_effort(s, c);
                if (u < *U) {
                    *U = u;
                    memcpy(s->centre, s->trial, (size_t)ws->n * sizeof *s->trial);
                    moved = 1;
                }
            }
        if (!moved) step *= 0.5;
    }
    return 0;
}

/* Newton steps on the central-difference gradient and Hessian of U in the
 * tangent chart, each kept only when U does not rise: they locate a smooth
 * minimum far below the compass resolution, where U is flat to rounding. */
static int refine(search *s, double *U, tlbf_error *err)
{
    tlbf_posture *ws = s->ws;
    const double h = REFINE_STEP;
    for (int iter = 0; iter < 4; ++iter) {
        int rc = null_basis(s, s->centre, &s->d, err);
        if (rc) return rc;
        int d = s->d;
        if (d == 0 || d > 8) return 0;
        double g[8], H[64], c[8] = {0};
        for (int k = 0; k < d; ++k) {
            c[k] = h;
            double up = trial_effort(s, c);
            c[k] = -h;
            double um = trial_effort(s, c);
            c[k] = 0;
            if (!isfinite(up) || !isfinite(um)) return 0;
            g[k] = (up - um) / (2 * h);
            H[k + d * k] = (up - 2 * *U + um) / (h * h);
        }
        for (int k = 0; k < d; ++k)
            for (int l = k + 1; l < d; ++l) {
                double v[4];
                for (int m = 0; m < 4; ++m) {
                    c[k] = m & 1 ? -h : h;
                    c[l] = m & 2 ? -h : h;
                    v[m] = trial_effort(s, c);
                }
                c[k] = c[l] = 0;
                H[k + d * l] = H[l + d * k] = (v[0] - v[1] - v[2] + v[3]) / (4 * h * h);
            }
        for (int k = 0; k < d; ++k)
            c[k] = -g[k];
        if (LAPACKE_dposv(LAPACK_COL_MAJOR, 'U', d, 1, H, d, c, d) != 0) return 0;
        double len = 0;
        for (int k = 0; k < d; ++k)
            len += c[k] * c[k];
        if (sqrt(len) > 10 * h) return 0; /* not a local quadratic model any more */
        double u = trial_effort(s, c);
        if (!(u <= *U * (1 + 1e-14))) return 0;
        *U = u;
        memcpy(s->centre, s->trial, (size_t)ws->n * sizeof *s->trial);
        if (sqrt(len) < 1e-12) return 0;
    }
    return 0;
}

int tlbf_posture_minimize(tlbf_posture *ws, const double target[3], double load_kg, double step0,
                          double *q, double *U, int *evaluations, tlbf_error *err)
{
    search s = {.ws = ws, .target = target, .load = load_kg};
    size_t n = (size_t)ws->n, p = (size_t)ws->p;
    s.N = malloc(p * p * sizeof *s.N + 1);
    s.centre = malloc(n * sizeof *s.centre + 1);
    s.trial = malloc(n * sizeof *s.trial + 1);
    int rc = s.N && s.centre && s.trial ? 0 : tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    if (!rc && p > 64) rc = tlbf_error_set(err, TLBF_EUNSUPPORTED, "more than 64 coordinates");
    if (!rc) {
        memcpy(s.centre, q, n * sizeof *q);
        double c0[64] = {0};
        rc = null_basis(&s, s.centre, &s.d, err);
        if (!rc) *U = trial_effort(&s, c0);
        if (!rc && !isfinite(*U))
            rc = tlbf_error_set(err, TLBF_EINFEASIBLE,
                                "the search's starting posture has no finite effort");
        if (!rc) memcpy(s.centre, s.trial, n * sizeof *q);
    }
    if (!rc) rc = compass(&s, step0 > 0 ? step0 : 0.05, U, err);
    if (!rc) rc = refine(&s, U, err);
    if (!rc) memcpy(q, s.centre, n * sizeof *q);
    if (evaluations) *evaluations = s.evaluations;
    free(s.N);
    free(s.centre);
    free(s.trial);
    return rc;
}
