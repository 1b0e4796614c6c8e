/* so_frame.c - one frame of static optimization (docs/static-optimization.md):
 * the equality G (B^T x + R x_res) = G (tau_id - tau_passive) built from the
 * muscle set, and its solve by the QP layer (P = 2) or Ipopt (so_nlp.c). */
#include "so_internal.h"

#include "tlbf_muscle.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void tlbf_so_options_default(tlbf_so_options *o)
{
    memset(o, 0, sizeof *o);
    o->lowpass_hz = -1.0;
    o->exponent = 2.0;
    o->physiology = 1;
    o->solver = TLBF_QP_SPHERE;
    tlbf_qp_options_default(&o->qp);
    o->t_from = -INFINITY;
    o->t_to = INFINITY;
    o->engine = TLBF_PATHS_ANALYTIC;
    o->met_tol = 1e-6;
}

/* The unmet-frame fallback weighs the squared residual (in units of the
 * demand) this much above the activations: the residual is then the smallest
 * the bounds allow, to about 1/weight of the demand. */
#define SO_FALLBACK_WEIGHT 1e8

static double *take(size_t n, int *failed)
{
    double *p = calloc(n ? n : 1, sizeof *p);
    if (!p) *failed = 1;
    return p;
}

static int alloc_arrays(so_ws *ws)
{
    int failed = 0;
    const size_t n = (size_t)ws->n, r = (size_t)ws->r, nx = (size_t)ws->nx, m = (size_t)ws->m;
    ws->length = take(r, &failed);
    ws->L = take(r * n, &failed);
    ws->ldot = take(r, &failed);
    ws->E = take(n * m, &failed);
    ws->gain = take(nx, &failed);
    ws->passive = take(r, &failed);
    ws->tau_p = take(n, &failed);
    ws->demand = take(n, &failed);
    ws->Aeq = take(m * nx, &failed);
    ws->beq = take(m, &failed);
    ws->lb = take(nx, &failed);
    ws->ub = take(nx, &failed);
    ws->x = take(nx, &failed);
    ws->force = take(nx, &failed);
    return failed ? TLBF_ENOMEM : TLBF_OK;
}

/* The unknowns' bounds: muscles [0, 1], reserves their controls' range. */
static void set_bounds(so_ws *ws)
{
    for (int i = 0; i < ws->r; ++i) {
        ws->lb[i] = 0.0;
        ws->ub[i] = 1.0;
    }
    for (int j = 0; j < ws->nres; ++j) {
        const tlbf_so_reserve *rv = &ws->opt.reserves->items[j];
        ws->lb[ws->r + j] = rv->min_control;
        ws->ub[ws->r + j] = rv->max_control;
        ws->gain[ws->r + j] = rv->optimal_force;
    }
}

static int alloc_solvers(so_ws *ws, tlbf_error *err)
{
    int rc;
    if (ws->opt.exponent != 2.0) {
        rc = so_nlp_create(ws->nx, ws->m, &ws->nlp, err);
    } else {
        ws->qp = tlbf_qp_alloc(ws->opt.solver, ws->nx, 0, ws->m, &ws->opt.qp, err);
        if (!ws->qp) return err && err->code ? err->code : TLBF_ENOMEM;
        rc = tlbf_qp_solution_alloc(&ws->sol, ws->nx, 0, ws->m, err);
    }
    if (rc) return rc;
    /* the fallback's problem has nx + m unknowns; the active-set reference solves it */
    tlbf_qp_problem shape = {.n = ws->nx, .m_eq = ws->m, .ldaeq = ws->m};
    ws->fstorage = calloc(tlbf_qp_reserve_storage(&shape) + 1, sizeof *ws->fstorage);
    if (!ws->fstorage)
        return tlbf_error_set(err, TLBF_ENOMEM, "static optimization: out of memory");
    ws->fallback = tlbf_qp_alloc(TLBF_QP_ACTIVE_SET, ws->nx + ws->m, 0, ws->m, NULL, err);
    if (!ws->fallback) return err && err->code ? err->code : TLBF_ENOMEM;
    return tlbf_qp_solution_alloc(&ws->fsol, ws->nx + ws->m, 0, ws->m, err);
}

/* OpenSim 2's muscle parameters, when its rules give F_ii. */
static int opensim2_muscles(so_ws *ws, tlbf_error *err)
{
    if (!ws->opt.physiology || ws->opt.rules != TLBF_OPENSIM_2) return TLBF_OK;
    return fwd_thelen2_init_set(ws->set, "static optimization physiology", &ws->thelen2, err);
}

int so_ws_create(const tlbf_system *sys, const tlbf_so_options *opt, so_ws *ws, tlbf_error *err)
{
    memset(ws, 0, sizeof *ws);
    ws->sys = sys;
    ws->opt = *opt;
    int rc = tlbf_muscle_set_create(sys, opt->engine, &ws->set, err);
    if (rc) return rc;
    ws->n = tlbf_system_n(sys);
    ws->r = tlbf_muscle_set_count(ws->set);
    ws->nres = opt->reserves ? opt->reserves->count : 0;
    ws->nx = ws->r + ws->nres;
    ws->constrained = tlbf_system_nc(sys) > 0;
    ws->m = tlbf_muscle_set_n_independent(ws->set);
    if (alloc_arrays(ws))
        return tlbf_error_set(err, TLBF_ENOMEM, "static optimization: out of memory");
    set_bounds(ws);
    rc = opensim2_muscles(ws, err);
    return rc ? rc : alloc_solvers(ws, err);
}

void so_ws_free(so_ws *ws)
{
    if (ws->set) tlbf_muscle_set_free(ws->set);
    free(ws->length);
    free(ws->L);
    free(ws->ldot);
    free(ws->E);
    free(ws->gain);
    free(ws->passive);
    free(ws->tau_p);
    free(ws->demand);
    free(ws->Aeq);
    free(ws->beq);
    free(ws->lb);
    free(ws->ub);
    free(ws->x);
    free(ws->force);
    if (ws->qp) tlbf_qp_free(ws->qp);
    if (ws->fallback) tlbf_qp_free(ws->fallback);
    tlbf_qp_solution_free(&ws->sol);
    tlbf_qp_solution_free(&ws->fsol);
    free(ws->fstorage);
    if (ws->nlp) so_nlp_free(ws->nlp);
    free(ws->thelen2);
    memset(ws, 0, sizeof *ws);
}

/* F_ii and the passive force of every muscle at the frame: OpenSim 4's
 * calcInextensibleTendonActiveFiberForce(s, 1) (rigid tendon, a = 1), or
 * OpenSim 2's isokinetic force at a = 1, whose passive part is inside F_ii. */
static int muscle_gains(so_ws *ws, tlbf_error *err)
{
    for (int i = 0; i < ws->r; ++i) {
        const tlbf_muscle_desc *md = tlbf_muscle_set_desc(ws->set, i);
        ws->passive[i] = 0.0;
        if (!ws->opt.physiology) {
            ws->gain[i] = md->max_isometric_force;
            continue;
        }
        if (ws->thelen2) {
            ws->gain[i] =
                fwd_thelen2_isokinetic_force(&ws->thelen2[i], ws->length[i], ws->ldot[i], 1.0);
            continue;
        }
        tlbf_muscle_eval e;
        int rc = tlbf_muscle_eval_rigid(tlbf_muscle_set_muscle(ws->set, i), ws->length[i],
                                        ws->ldot[i], 0.0, &e, err);
        if (rc) return rc;
        ws->gain[i] = e.active_gain;
        ws->passive[i] = e.passive_force;
    }
    return TLBF_OK;
}

/* Row k of G times the n-vector v (G = E^T, or the identity). */
static double g_row(const so_ws *ws, int k, const double *v)
{
    if (!ws->constrained) return v[k];
    double s = 0.0;
    for (int j = 0; j < ws->n; ++j)
        s += ws->E[j + (size_t)ws->n * k] * v[j];
    return s;
}

/* Aeq = G [B^T R] and beq = G (tau_id - tau_passive). */
static void build_equality(so_ws *ws, const double *tau_id)
{
    const int n = ws->n, r = ws->r, m = ws->m;
    for (int j = 0; j < n; ++j) {
        double tp = 0.0;
        if (ws->opt.count_passive)
            for (int i = 0; i < r; ++i)
                tp -= ws->L[i + (size_t)r * j] * ws->passive[i];
        ws->tau_p[j] = tp;
        ws->demand[j] = tau_id[j] - tp;
    }
    for (int k = 0; k < m; ++k)
        ws->beq[k] = g_row(ws, k, ws->demand);
    for (int i = 0; i < r; ++i)
        for (int k = 0; k < m; ++k) {
            /* G (-L^T)_i F_ii */
            double s = 0.0;
            if (!ws->constrained)
                s = -ws->L[i + (size_t)r * k];
            else
                for (int j = 0; j < n; ++j)
                    s -= ws->E[j + (size_t)n * k] * ws->L[i + (size_t)r * j];
            ws->Aeq[k + (size_t)m * i] = s * ws->gain[i];
        }
    for (int q = 0; q < ws->nres; ++q) {
        const int c = ws->opt.reserves->items[q].coordinate, col = r + q;
        for (int k = 0; k < m; ++k) {
            double e = ws->constrained ? ws->E[c + (size_t)n * k] : (k == c ? 1.0 : 0.0);
            ws->Aeq[k + (size_t)m * col] = e * ws->gain[col];
        }
    }
}

/* max |Aeq x - beq| and its row */
static double residual(const so_ws *ws, const double *x, int *worst)
{
    double worst_v = 0.0;
    *worst = 0;
    for (int k = 0; k < ws->m; ++k) {
        double s = -ws->beq[k];
        for (int i = 0; i < ws->nx; ++i)
            s += ws->Aeq[k + (size_t)ws->m * i] * x[i];
        if (fabs(s) > worst_v || !isfinite(s)) {
            worst_v = fabs(s);
            *worst = k;
        }
    }
    return worst_v;
}

static void problem_of(const so_ws *ws, tlbf_qp_problem *p)
{
    memset(p, 0, sizeof *p);
    p->n = ws->nx;
    p->m_eq = ws->m;
    p->Aeq = ws->Aeq;
    p->ldaeq = ws->m;
    p->beq = ws->beq;
    p->lb = ws->lb;
    p->ub = ws->ub;
}

/* The least-squares best within the bounds (tlbf_qp_reserve_problem). */
static int solve_fallback(so_ws *ws, const tlbf_qp_problem *p, tlbf_so_frame *fr, tlbf_error *err)
{
    double scale = 1.0;
    for (int k = 0; k < ws->m; ++k)
        scale = fmax(scale, fabs(ws->beq[k]));
    tlbf_qp_problem aug;
    int rc =
        tlbf_qp_reserve_problem(p, SO_FALLBACK_WEIGHT / (scale * scale), &aug, ws->fstorage, err);
    if (!rc) rc = tlbf_qp_solve(ws->fallback, &aug, &ws->fsol, err);
    if (rc) return tlbf_error_prefix(err, "least-squares fallback: ");
    memcpy(ws->x, ws->fsol.x, (size_t)ws->nx * sizeof *ws->x);
    fr->status = ws->fsol.status;
    fr->kkt = tlbf_qp_kkt_max(&ws->fsol.kkt);
    fr->iterations = ws->fsol.iterations;
    return TLBF_OK;
}

static int solve_qp(so_ws *ws, tlbf_so_frame *fr, tlbf_error *err)
{
    tlbf_qp_problem p;
    problem_of(ws, &p);
    tlbf_error qerr;
    tlbf_error_clear(&qerr);
    int rc = tlbf_qp_solve(ws->qp, &p, &ws->sol, &qerr);
    if (rc == TLBF_EINFEASIBLE) return solve_fallback(ws, &p, fr, err);
    if (rc && rc != TLBF_ETOLERANCE && rc != TLBF_EMAXITER)
        return tlbf_error_set(err, rc, "%s QP: %s", tlbf_qp_solver_name(ws->opt.solver),
                              qerr.message);
    memcpy(ws->x, ws->sol.x, (size_t)ws->nx * sizeof *ws->x);
    fr->status = ws->sol.status;
    fr->kkt = tlbf_qp_kkt_max(&ws->sol.kkt);
    fr->iterations = ws->sol.iterations + ws->sol.polish_iterations;
    return TLBF_OK;
}

int so_ws_solve(so_ws *ws, tlbf_state *st, const double *tau_id, tlbf_so_frame *fr, tlbf_error *err)
{
    memset(fr, 0, sizeof *fr);
    int rc = tlbf_muscle_paths(ws->set, st, ws->length, ws->L, ws->ldot, err);
    if (!rc && ws->constrained) rc = tlbf_muscle_set_constraint_basis(ws->set, st, ws->E, err);
    if (!rc) rc = muscle_gains(ws, err);
    if (rc) return rc;
    build_equality(ws, tau_id);
    if (ws->nlp) {
        fr->kkt = NAN;
        rc = so_nlp_solve(ws->nlp, ws->opt.exponent, ws->Aeq, ws->beq, ws->lb, ws->ub, ws->x,
                          &fr->iterations, &fr->status, err);
        if (rc == TLBF_EINFEASIBLE) {
            tlbf_qp_problem p;
            problem_of(ws, &p);
            rc = solve_fallback(ws, &p, fr, err);
        }
    } else {
        rc = solve_qp(ws, fr, err);
    }
    if (rc) return rc;
    double demand = 1.0, obj = 0.0;
    for (int k = 0; k < ws->m; ++k)
        demand = fmax(demand, fabs(ws->beq[k]));
    for (int i = 0; i < ws->nx; ++i) {
        ws->force[i] = ws->x[i] * ws->gain[i];
        obj += pow(fabs(ws->x[i]), ws->opt.exponent);
    }
    fr->n_columns = ws->nx;
    fr->activation = ws->x;
    fr->force = ws->force;
    fr->objective = obj;
    fr->residual = residual(ws, ws->x, &fr->worst_row);
    fr->met = fr->residual <= ws->opt.met_tol * demand;
    return TLBF_OK;
}
