/* effort.c - the activation QP and muscle effort at a state (tlbf_analysis.h,
 * docs/math.md sec. 6-7): B^T = -L^T F and the passive generalized force from
 * the muscle set, the least-norm activations (47) and their effort (48), the
 * bounded QP (50)/(52) through the QP layer, the capacity (49). */
#include "tlbf_analysis.h"

#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "forward_internal.h"
#include "tlbf_muscle.h"

struct tlbf_effort {
    tlbf_muscle_set *set;
    const tlbf_system *sys;
    tlbf_effort_options opt;
    int r, n, p, m_max, nv_max;     /* nv_max = r + n: muscles and one actuator per coordinate */
    int n_unsolved, first_unsolved; /* of the last evaluation (skip_unsolved) */
    double *length, *L, *ldot;      /* r, r x n, r */
    double *gain, *fpass;           /* r: F_ii and f_pass */
    double *BT, *taup;              /* n x r, n */
    double *E, *g, *Gs, *rhs_s;     /* n x p, n, p x n, p: the static problem */
    double *Aeq, *beq;              /* m_max x nv_max, m_max: G [B^T, S^T F], rhs - G tau_passive */
    double *ls_A, *ls_b, *sv;       /* copies for the least-norm solve (dgelss) */
    double *lwork;
    int n_lwork;
    double *lb, *ub;    /* nv_max: [0, 1] for muscles, free for actuators */
    double *H, *f, *BE; /* nv x nv, nv: bounded least squares; r x p: B E */
    double *aln, *xall; /* nv_max: the least-norm point, the QP's point */
    tlbf_qp_workspace *qp;
    tlbf_qp_solution sol;
    tlbf_qp_workspace *lsq; /* active set over the bounds only */
    tlbf_qp_solution lsq_sol;
    fwd_thelen2 *thelen2; /* r, with OpenSim 2's rules: its muscle parameters */
};

void tlbf_effort_free(tlbf_effort *ws)
{
    if (!ws) return;
    tlbf_qp_free(ws->qp);
    tlbf_qp_free(ws->lsq);
    tlbf_qp_solution_free(&ws->sol);
    tlbf_qp_solution_free(&ws->lsq_sol);
    double **arrays[] = {&ws->length, &ws->L,    &ws->ldot, &ws->gain, &ws->fpass, &ws->BT,
                         &ws->taup,   &ws->E,    &ws->g,    &ws->Gs,   &ws->rhs_s, &ws->Aeq,
                         &ws->beq,    &ws->ls_A, &ws->ls_b, &ws->sv,   &ws->lwork, &ws->lb,
                         &ws->ub,     &ws->H,    &ws->f,    &ws->BE,   &ws->aln,   &ws->xall};
    for (size_t k = 0; k < sizeof arrays / sizeof arrays[0]; ++k)
        free(*arrays[k]);
    free(ws->thelen2);
    free(ws);
}

/* dgelss's workspace for an m x r least-norm solve, queried once at the
 * largest m (the requirement grows with the sizes). */
static int least_norm_workspace(tlbf_effort *ws, tlbf_error *err)
{
    int m = ws->m_max, r = ws->nv_max, ldb = m > r ? m : r, rank = 0;
    double query = 0.0;
    lapack_int info = LAPACKE_dgelss_work(LAPACK_COL_MAJOR, m, r, 1, ws->ls_A, m, ws->ls_b, ldb,
                                          ws->sv, -1.0, &rank, &query, -1);
    if (info != 0)
        return tlbf_error_set(err, TLBF_ENUMERIC, "tlbf_effort_create: workspace query failed (%d)",
                              (int)info);
    ws->n_lwork = (int)query + 1;
    ws->lwork = malloc(sizeof(double) * (size_t)ws->n_lwork);
    return ws->lwork ? 0 : tlbf_error_set(err, TLBF_ENOMEM, "tlbf_effort_create: out of memory");
}

static int alloc_arrays(tlbf_effort *ws, tlbf_error *err)
{
    size_t r = (size_t)ws->r, n = (size_t)ws->n, p = (size_t)ws->p, m = (size_t)ws->m_max;
    size_t v = (size_t)ws->nv_max, ldb = m > v ? m : v;
    struct {
        double **ptr;
        size_t count;
    } arrays[] = {{&ws->length, r}, {&ws->L, r * n},    {&ws->ldot, r},   {&ws->gain, r},
                  {&ws->fpass, r},  {&ws->BT, n * r},   {&ws->taup, n},   {&ws->E, n * p},
                  {&ws->g, n},      {&ws->Gs, p * n},   {&ws->rhs_s, p},  {&ws->Aeq, m * v},
                  {&ws->beq, m},    {&ws->ls_A, m * v}, {&ws->ls_b, ldb}, {&ws->sv, ldb},
                  {&ws->lb, v},     {&ws->ub, v},       {&ws->H, v * v},  {&ws->f, v},
                  {&ws->BE, r * p}, {&ws->aln, v},      {&ws->xall, v}};
    for (size_t k = 0; k < sizeof arrays / sizeof arrays[0]; ++k) {
        *arrays[k].ptr = calloc(arrays[k].count ? arrays[k].count : 1, sizeof(double));
        if (!*arrays[k].ptr)
            return tlbf_error_set(err, TLBF_ENOMEM, "tlbf_effort_create: out of memory");
    }
    for (size_t i = 0; i < v; ++i) {
        ws->lb[i] = i < r ? 0.0 : -INFINITY;
        ws->ub[i] = i < r ? 1.0 : INFINITY;
    }
    return 0;
}

/* OpenSim 2's muscle parameters, when its rules give F_ii. */
static int opensim2_muscles(tlbf_effort *ws, tlbf_error *err)
{
    if (!ws->opt.physiology || ws->opt.rules != TLBF_OPENSIM_2) return 0;
    return fwd_thelen2_init_set(ws->set, "force per unit activation", &ws->thelen2, err);
}

int tlbf_effort_create(tlbf_muscle_set *set, const tlbf_effort_options *opt, tlbf_effort **out,
                       tlbf_error *err)
{
    if (!set || !out) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_effort_create: NULL argument");
    *out = NULL;
    tlbf_effort *ws = calloc(1, sizeof *ws);
    if (!ws) return tlbf_error_set(err, TLBF_ENOMEM, "tlbf_effort_create: out of memory");
    ws->set = set;
    ws->sys = tlbf_muscle_set_system(set);
    if (opt)
        ws->opt = *opt;
    else
        tlbf_effort_options_default(&ws->opt);
    ws->r = tlbf_muscle_set_count(set);
    ws->n = tlbf_system_n(ws->sys);
    ws->p = tlbf_muscle_set_n_independent(set);
    ws->m_max = ws->n; /* more rows than coordinates are necessarily dependent */
    ws->nv_max = ws->r + ws->n;
    int rc = 0;
    if (ws->r < 1)
        rc = tlbf_error_set(err, TLBF_EINVAL,
                            "tlbf_effort_create: model '%s' has no muscles to share the load",
                            tlbf_system_desc(ws->sys)->name);
    if (!rc && ws->opt.rules == TLBF_OPENSIM_AUTO) {
        char why[300];
        ws->opt.rules = fwd_opensim2_is_default(tlbf_system_desc(ws->sys), why, sizeof why)
            ? TLBF_OPENSIM_2
            : TLBF_OPENSIM_4;
    }
    if (!rc && ws->opt.rules != TLBF_OPENSIM_4 && ws->opt.rules != TLBF_OPENSIM_2)
        rc = tlbf_error_set(err, TLBF_EINVAL, "tlbf_effort_create: unknown muscle rules %d",
                            (int)ws->opt.rules);
    if (!rc) rc = alloc_arrays(ws, err);
    if (!rc) rc = opensim2_muscles(ws, err);
    if (!rc) rc = least_norm_workspace(ws, err);
    if (!rc) rc = tlbf_qp_solution_alloc(&ws->sol, ws->nv_max, 0, ws->m_max, err);
    if (!rc) rc = tlbf_qp_solution_alloc(&ws->lsq_sol, ws->nv_max, 0, 0, err);
    if (!rc &&
        !(ws->qp = tlbf_qp_alloc(ws->opt.solver, ws->nv_max, 0, ws->m_max, &ws->opt.qp, err)))
        rc = err && err->code ? err->code : TLBF_ENOMEM;
    if (!rc && !(ws->lsq = tlbf_qp_alloc(TLBF_QP_ACTIVE_SET, ws->nv_max, 0, 0, NULL, err)))
        rc = err && err->code ? err->code : TLBF_ENOMEM;
    if (rc) {
        tlbf_effort_free(ws);
        return rc;
    }
    *out = ws;
    return 0;
}

tlbf_opensim_rules tlbf_effort_rules(const tlbf_effort *ws)
{
    return ws->opt.rules;
}

/* Muscles whose path the engine could not solve: their rows of L zero,
 * marked by a NaN length (muscle_gains gives them no force). */
static int leave_out_unsolved(tlbf_effort *ws)
{
    int r = ws->r;
    for (int i = 0; i < r; ++i) {
        if (tlbf_muscle_path_solved(ws->set, i)) continue;
        if (ws->n_unsolved++ == 0) ws->first_unsolved = i;
        ws->length[i] = NAN;
        ws->ldot[i] = 0.0;
        for (int j = 0; j < ws->n; ++j)
            ws->L[i + (size_t)r * j] = 0.0;
    }
    return 0;
}

/* F_ii and f_pass of every muscle at the last path evaluation. */
static int muscle_gains(tlbf_effort *ws, tlbf_error *err)
{
    for (int i = 0; i < ws->r; ++i) {
        if (isnan(ws->length[i])) { /* left out: unsolved path */
            ws->gain[i] = ws->fpass[i] = 0.0;
            continue;
        }
        if (!ws->opt.physiology) {
            ws->gain[i] = tlbf_muscle_set_desc(ws->set, i)->max_isometric_force;
            ws->fpass[i] = 0.0;
            continue;
        }
        if (ws->thelen2) { /* OpenSim 2: the passive force is inside F_ii */
            ws->gain[i] = fwd_thelen2_isokinetic_force(&ws->thelen2[i], ws->length[i],
                                                       ws->opt.speed_scale * ws->ldot[i], 1.0);
            ws->fpass[i] = 0.0;
            continue;
        }
        tlbf_muscle_eval e;
        int rc = tlbf_muscle_eval_rigid(tlbf_muscle_set_muscle(ws->set, i), ws->length[i],
                                        ws->opt.speed_scale * ws->ldot[i], 1.0, &e, err);
        if (rc) return rc;
        ws->gain[i] = e.active_gain;
        ws->fpass[i] = e.passive_force;
    }
    return 0;
}

int tlbf_effort_matrices(tlbf_effort *ws, tlbf_state *st, double *BT, double *tau_passive,
                         tlbf_error *err)
{
    if (!ws || !st) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_effort_matrices: NULL argument");
    ws->n_unsolved = 0;
    ws->first_unsolved = -1;
    int rc = tlbf_muscle_paths(ws->set, st, ws->length, ws->L, ws->ldot, err);
    if (rc == TLBF_ENUMERIC && ws->opt.skip_unsolved) rc = leave_out_unsolved(ws);
    if (!rc) rc = muscle_gains(ws, err);
    if (rc) return rc;
    int r = ws->r, n = ws->n;
    for (int j = 0; j < n; ++j) {
        double tp = 0.0;
        for (int i = 0; i < r; ++i) {
            double Lij = ws->L[i + (size_t)r * j];
            ws->BT[j + (size_t)n * i] = -Lij * ws->gain[i];
            tp -= Lij * ws->fpass[i];
        }
        ws->taup[j] = tp;
    }
    if (BT && BT != ws->BT) memcpy(BT, ws->BT, sizeof(double) * (size_t)n * r);
    if (tau_passive) memcpy(tau_passive, ws->taup, sizeof(double) * (size_t)n);
    return 0;
}

/* The least-norm point of (47) for Aeq x = beq (m x nv) into ws->aln: the
 * minimum-norm least-squares point when the rows are dependent or the demand
 * is out of their range. Returns the rank, or a negative code. */
static int least_norm(tlbf_effort *ws, int m, int nv, tlbf_error *err)
{
    int ldb = m > nv ? m : nv, rank = 0;
    memcpy(ws->ls_A, ws->Aeq, sizeof(double) * (size_t)m * nv);
    memset(ws->ls_b, 0, sizeof(double) * (size_t)ldb);
    memcpy(ws->ls_b, ws->beq, sizeof(double) * (size_t)m);
    lapack_int info = LAPACKE_dgelss_work(LAPACK_COL_MAJOR, m, nv, 1, ws->ls_A, m, ws->ls_b, ldb,
                                          ws->sv, 1e-12, &rank, ws->lwork, ws->n_lwork);
    if (info != 0)
        return tlbf_error_set(err, TLBF_ENUMERIC,
                              "activation QP: the least-norm solve did not converge (LAPACK "
                              "dgelss %d)",
                              (int)info);
    memcpy(ws->aln, ws->ls_b, sizeof(double) * (size_t)nv);
    return rank;
}

/* max_k |(Aeq x - beq)_k| and its row */
static double equality_residual(const tlbf_effort *ws, int m, int nv, const double *x, int *row)
{
    double worst = 0.0;
    *row = 0;
    for (int k = 0; k < m; ++k) {
        double s = -ws->beq[k];
        for (int i = 0; i < nv; ++i)
            s += ws->Aeq[k + (size_t)m * i] * x[i];
        if (fabs(s) > worst || isnan(s)) {
            worst = fabs(s);
            *row = k;
        }
    }
    return worst;
}

/* The best point within the bounds when the demand cannot be met:
 * min 1/2 ||Aeq x - beq||^2 (+ a tiny multiple of ||x||^2 so that the point
 * is unique) over the bounds, by the active-set solver. */
static int bounded_least_squares(tlbf_effort *ws, int m, int nv, double *x, tlbf_error *err)
{
    cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, nv, nv, m, 1.0, ws->Aeq, m, ws->Aeq, m,
                0.0, ws->H, nv);
    cblas_dgemv(CblasColMajor, CblasTrans, m, nv, -1.0, ws->Aeq, m, ws->beq, 1, 0.0, ws->f, 1);
    double trace = 0.0;
    for (int i = 0; i < nv; ++i)
        trace += ws->H[i + (size_t)nv * i];
    double delta = 1e-10 * (trace > 0 ? trace / nv : 1.0);
    for (int i = 0; i < nv; ++i)
        ws->H[i + (size_t)nv * i] += delta;
    tlbf_qp_problem p = {.n = nv,
                         .H = ws->H,
                         .ldh = nv,
                         .f = ws->f,
                         .lb = ws->lb,
                         .ub = ws->ub,
                         .lda = 1,
                         .ldaeq = 1};
    ws->lsq_sol.n = nv; /* arrays sized for nv_max */
    tlbf_error e2 = {0};
    int rc = tlbf_qp_solve(ws->lsq, &p, &ws->lsq_sol, &e2);
    if (rc && rc != TLBF_ETOLERANCE) {
        if (err) *err = e2;
        return rc;
    }
    for (int i = 0; i < nv; ++i)
        x[i] = fmin(fmax(ws->lsq_sol.x[i], ws->lb[i]), ws->ub[i]);
    return 0;
}

static int check_qp_args(const tlbf_effort *ws, tlbf_state *st, int m, const double *G, int ldg,
                         const double *rhs, const double *a, tlbf_error *err)
{
    if (!ws || !st || (m > 0 && (!G || !rhs)) || !a)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_activation_qp: NULL argument");
    if (m < 1 || m > ws->m_max || ldg < m)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "tlbf_activation_qp: %d demand rows (leading dimension %d) for a "
                              "model of %d coordinates: expected 1 to %d rows",
                              m, ldg, ws->n, ws->m_max);
    for (int k = 0; k < m; ++k)
        if (!isfinite(rhs[k]))
            return tlbf_error_set(err, TLBF_ENUMERIC,
                                  "tlbf_activation_qp: demand row %d is not finite (%g)", k,
                                  rhs[k]);
    return 0;
}

static int check_actuators(const tlbf_effort *ws, int n_act, const int *coord,
                           const double *optimal_force, tlbf_error *err)
{
    if (n_act < 0 || n_act > ws->n || (n_act > 0 && (!coord || !optimal_force)))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "tlbf_activation_qp_actuated: %d actuators for a model of %d "
                              "coordinates (at most one per coordinate)",
                              n_act, ws->n);
    for (int j = 0; j < n_act; ++j) {
        if (coord[j] < 0 || coord[j] >= ws->n)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "tlbf_activation_qp_actuated: actuator %d acts on coordinate "
                                  "%d, not one of the model's 0..%d",
                                  j, coord[j], ws->n - 1);
        if (!(optimal_force[j] > 0 && isfinite(optimal_force[j])))
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "tlbf_activation_qp_actuated: the optimal force of the "
                                  "actuator on '%s' is %g: it must be positive and finite",
                                  tlbf_system_coordinate_name(ws->sys, coord[j]), optimal_force[j]);
    }
    return 0;
}

/* Aeq = G [B^T, S^T F], beq = rhs - G tau_passive at the matrices just
 * computed (S^T F: actuator j's column is optimal_force[j] e_coord[j]). */
static void demand_rows(tlbf_effort *ws, int m, const double *G, int ldg, const double *rhs,
                        int n_act, const int *coord, const double *optimal_force)
{
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, m, ws->r, ws->n, 1.0, G, ldg, ws->BT,
                ws->n, 0.0, ws->Aeq, m);
    for (int j = 0; j < n_act; ++j)
        for (int k = 0; k < m; ++k)
            ws->Aeq[k + (size_t)m * (ws->r + j)] = G[k + (size_t)ldg * coord[j]] * optimal_force[j];
    memcpy(ws->beq, rhs, sizeof(double) * (size_t)m);
    cblas_dgemv(CblasColMajor, CblasNoTrans, m, ws->n, -1.0, G, ldg, ws->taup, 1, 1.0, ws->beq, 1);
}

static double squared_norm(const double *x, int n)
{
    double s = 0.0;
    for (int i = 0; i < n; ++i)
        s += x[i] * x[i];
    return s;
}

/* The least-norm point (47) and its effort (48) into out; returns the rank
 * or a negative code. */
static int least_norm_effort(tlbf_effort *ws, int m, int nv, tlbf_effort_result *out,
                             tlbf_error *err)
{
    int rank = least_norm(ws, m, nv, err), row;
    if (rank < 0) return rank;
    double demand = 0.0;
    for (int k = 0; k < m; ++k)
        demand = fmax(demand, fabs(ws->beq[k]));
    double tol = fmax(ws->opt.qp.feas_tol, 1e-9) * fmax(1.0, demand);
    /* the closed form rhs^T (G B^T B G^T)^-1 rhs is the squared norm of the
     * least-norm point, when that point meets the demand */
    int reachable = equality_residual(ws, m, nv, ws->aln, &row) <= tol;
    out->U_least_norm = reachable ? squared_norm(ws->aln, nv) : INFINITY;
    for (int i = 0; i < ws->r; ++i)
        if (ws->aln[i] < 0.0 || ws->aln[i] > 1.0) out->bounds_active = 1;
    return rank;
}

/* The bounded QP over nv variables (muscles first) of the rows in ws. */
static int solve_rows(tlbf_effort *ws, int m, int nv, const double *rhs, double *xall,
                      tlbf_effort_result *res, tlbf_error *err)
{
    tlbf_effort_result out = {.status = TLBF_QP_OPTIMAL,
                              .feasible = 1,
                              .unsolved = ws->n_unsolved,
                              .first_unsolved = ws->first_unsolved};
    int rc = least_norm_effort(ws, m, nv, &out, err), row = 0;
    if (rc < 0) return rc;
    tlbf_qp_problem p = {.n = nv,
                         .m_eq = m,
                         .Aeq = ws->Aeq,
                         .ldaeq = m,
                         .beq = ws->beq,
                         .lb = ws->lb,
                         .ub = ws->ub,
                         .lda = 1};
    /* the solution arrays are sized for the largest problem; the solver
     * checks these sizes against the problem's */
    ws->sol.n = nv;
    ws->sol.m_eq = m;
    tlbf_error qerr = {0};
    rc = tlbf_qp_solve(ws->qp, &p, &ws->sol, &qerr);
    out.status = ws->sol.status;
    out.kkt = tlbf_qp_kkt_max(&ws->sol.kkt);
    if (rc == 0) {
        /* within the solver's feasibility tolerance of the bounds: onto them, so that the
         * activations are exactly in [0, 1] */
        for (int i = 0; i < nv; ++i)
            xall[i] = fmin(fmax(ws->sol.x[i], ws->lb[i]), ws->ub[i]);
        out.U = squared_norm(xall, nv);
        out.residual = equality_residual(ws, m, nv, xall, &row);
        if (res) *res = out;
        return 0;
    }
    if (rc != TLBF_EINFEASIBLE) {
        if (err) *err = qerr;
        if (res) *res = out;
        return rc;
    }
    rc = bounded_least_squares(ws, m, nv, xall, err);
    if (rc) return rc;
    out.feasible = 0;
    out.status = TLBF_QP_INFEASIBLE;
    out.U = INFINITY;
    out.residual = equality_residual(ws, m, nv, xall, &row);
    if (res) *res = out;
    double reached = rhs[row] - ws->beq[row];
    for (int i = 0; i < nv; ++i)
        reached += ws->Aeq[row + (size_t)m * i] * xall[i];
    return tlbf_error_set(err, TLBF_EINFEASIBLE,
                          "activation QP: the muscles cannot meet the demand with activations in "
                          "[0, 1]: the best activations miss it by %.6g (demand row %d: %.6g "
                          "asked, %.6g reached)",
                          out.residual, row, rhs[row], reached);
}

int tlbf_activation_qp(tlbf_effort *ws, tlbf_state *st, int m, const double *G, int ldg,
                       const double *rhs, double *a, double *a_least_norm, tlbf_effort_result *res,
                       tlbf_error *err)
{
    int rc = check_qp_args(ws, st, m, G, ldg, rhs, a, err);
    if (!rc) rc = tlbf_effort_matrices(ws, st, NULL, NULL, err);
    if (rc) return rc;
    demand_rows(ws, m, G, ldg, rhs, 0, NULL, NULL);
    rc = solve_rows(ws, m, ws->r, rhs, a, res, err);
    if (a_least_norm) memcpy(a_least_norm, ws->aln, sizeof(double) * (size_t)ws->r);
    return rc;
}

int tlbf_activation_qp_actuated(tlbf_effort *ws, tlbf_state *st, int m, const double *G, int ldg,
                                const double *rhs, int n_act, const int *coord,
                                const double *optimal_force, double *a, double *x,
                                tlbf_effort_result *res, tlbf_error *err)
{
    int rc = check_qp_args(ws, st, m, G, ldg, rhs, a, err);
    if (!rc) rc = check_actuators(ws, n_act, coord, optimal_force, err);
    if (!rc && n_act > 0 && !x)
        rc = tlbf_error_set(err, TLBF_EINVAL, "tlbf_activation_qp_actuated: NULL argument");
    if (!rc) rc = tlbf_effort_matrices(ws, st, NULL, NULL, err);
    if (rc) return rc;
    demand_rows(ws, m, G, ldg, rhs, n_act, coord, optimal_force);
    int r = ws->r, nv = r + n_act;
    rc = solve_rows(ws, m, nv, rhs, ws->xall, res, err);
    memcpy(a, ws->xall, sizeof(double) * (size_t)r);
    if (n_act) memcpy(x, ws->xall + r, sizeof(double) * (size_t)n_act);
    return rc;
}

int tlbf_effort_static(tlbf_effort *ws, tlbf_state *st, const double *tau_load, double *a,
                       tlbf_effort_result *res, tlbf_error *err)
{
    if (!ws || !st || !a)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_effort_static: NULL argument");
    int n = ws->n, p = ws->p;
    int rc = tlbf_muscle_set_constraint_basis(ws->set, st, ws->E, err);
    if (!rc) rc = tlbf_gravity(ws->sys, st, ws->g, err);
    if (rc) return rc;
    if (tau_load)
        for (int j = 0; j < n; ++j)
            ws->g[j] += tau_load[j];
    for (int k = 0; k < p; ++k) {
        double s = 0.0;
        for (int j = 0; j < n; ++j) {
            ws->Gs[k + (size_t)p * j] = ws->E[j + (size_t)n * k];
            s += ws->E[j + (size_t)n * k] * ws->g[j];
        }
        ws->rhs_s[k] = s;
    }
    return tlbf_activation_qp(ws, st, p, ws->Gs, p, ws->rhs_s, a, NULL, res, err);
}

int tlbf_effort_capacity(tlbf_effort *ws, tlbf_state *st, double *C, tlbf_error *err)
{
    if (!ws || !st || !C)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_effort_capacity: NULL argument");
    int r = ws->r, n = ws->n, p = ws->p;
    int rc = tlbf_effort_matrices(ws, st, NULL, NULL, err);
    if (!rc) rc = tlbf_muscle_set_constraint_basis(ws->set, st, ws->E, err);
    if (rc) return rc;
    /* B E (r x p) with B = (B^T)^T, then C = (B E)^T (B E) */
    cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, r, p, n, 1.0, ws->BT, n, ws->E, n, 0.0,
                ws->BE, r);
    cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, p, p, r, 1.0, ws->BE, r, ws->BE, r, 0.0, C,
                p);
    return 0;
}

const double *tlbf_effort_last_BT(const tlbf_effort *ws)
{
    return ws ? ws->BT : NULL;
}

const double *tlbf_effort_last_tau_passive(const tlbf_effort *ws)
{
    return ws ? ws->taup : NULL;
}
