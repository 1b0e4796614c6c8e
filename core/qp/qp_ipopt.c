/* qp_ipopt.c - the QP through Ipopt's C interface (IpStdCInterface.h).
 *
 * Constraints g(x) = [Aeq x; A x] with g_L = [beq; -inf], g_U = [beq; b];
 * variable bounds passed as Ipopt's x_L, x_U. The Jacobian and the Hessian
 * (exact, constant: hessian_constant, jac_c_constant, jac_d_constant) are
 * passed with the problem's sparsity (structural zeros of A, Aeq, H dropped).
 * Output is silenced (print_level 0, sb yes, no options file).
 *
 * Ipopt's multipliers satisfy grad f + J^T mult_g - z_L + z_U = 0, which is
 * quadprog's convention directly. Ipopt copies the bounds when a problem is
 * created, so each solve creates and frees one IpoptProblem: Ipopt allocates
 * internally; this file allocates nothing per solve.
 *
 * Symbol clash: Simbody's libSimTKmath.so.3.7 (linked into every tlbf program
 * through the bridge) embeds an old Ipopt and exports the same C interface
 * names (CreateIpoptProblem, IpoptSolve, AddIpopt*Option, ...). The dynamic
 * linker binds to whichever library comes first, which is SimTKmath, and
 * mixing the two crashes. So the C interface is looked up explicitly in
 * Debian's libipopt.so.1 with dlsym, whatever the link order. */
#define _POSIX_C_SOURCE 200809L
#include "qp_internal.h"

#include <IpStdCInterface.h>
#include <dlfcn.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Ipopt's C interface, resolved in libipopt itself */
typedef struct ipopt_api {
    IpoptProblem (*create)(Index, Number *, Number *, Index, Number *, Number *, Index, Index,
                           Index, Eval_F_CB, Eval_G_CB, Eval_Grad_F_CB, Eval_Jac_G_CB, Eval_H_CB);
    void (*free_problem)(IpoptProblem);
    Bool (*add_str)(IpoptProblem, char *, char *);
    Bool (*add_num)(IpoptProblem, char *, Number);
    Bool (*add_int)(IpoptProblem, char *, Int);
    Bool (*set_callback)(IpoptProblem, Intermediate_CB);
    enum ApplicationReturnStatus (*solve)(IpoptProblem, Number *, Number *, Number *, Number *,
                                          Number *, Number *, UserDataPtr);
} ipopt_api;

static int lookup(void *h, const char *name, void *fp, size_t size, tlbf_error *err)
{
    void *sym = dlsym(h, name);
    if (!sym)
        return tlbf_error_set(err, TLBF_EUNSUPPORTED, "ipopt: symbol %s not found in libipopt",
                              name);
    memcpy(fp, &sym, size);
    return 0;
}

static int load_api(ipopt_api *api, tlbf_error *err)
{
    void *h = dlopen("libipopt.so.1", RTLD_NOW | RTLD_LOCAL);
    if (!h) h = dlopen("libipopt.so", RTLD_NOW | RTLD_LOCAL);
    if (!h)
        return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                              "ipopt: cannot load libipopt.so.1 (install coinor-libipopt1v5): %s",
                              dlerror());
    int rc = 0;
    rc = rc ? rc : lookup(h, "CreateIpoptProblem", &api->create, sizeof api->create, err);
    rc = rc ? rc : lookup(h, "FreeIpoptProblem", &api->free_problem, sizeof api->free_problem, err);
    rc = rc ? rc : lookup(h, "AddIpoptStrOption", &api->add_str, sizeof api->add_str, err);
    rc = rc ? rc : lookup(h, "AddIpoptNumOption", &api->add_num, sizeof api->add_num, err);
    rc = rc ? rc : lookup(h, "AddIpoptIntOption", &api->add_int, sizeof api->add_int, err);
    rc = rc
        ? rc
        : lookup(h, "SetIntermediateCallback", &api->set_callback, sizeof api->set_callback, err);
    rc = rc ? rc : lookup(h, "IpoptSolve", &api->solve, sizeof api->solve, err);
    /* the handle stays open for the life of the process (libipopt is NEEDED anyway) */
    return rc;
}

struct qp_ipopt {
    ipopt_api api;
    int n, mi, me;
    int *jrow, *jcol; /* Jacobian structure, (me + mi) n max */
    double *jval;
    int *hrow, *hcol; /* Hessian lower triangle, n (n + 1) / 2 max */
    double *hval;
    double *xl, *xu, *gl, *gu, *mult_g, *mult_l, *mult_u;
    double *x1, *g1, *l1, *u1; /* the first pass's answer, kept if the second fails */
    int nj, nh;
    int iter;
    const tlbf_qp_problem *p;
};

qp_ipopt *qp_ipopt_alloc(int n, int mi, int me, tlbf_error *err)
{
    qp_ipopt *q = qp_calloc(1, sizeof *q, err);
    if (!q) return NULL;
    q->n = n;
    q->mi = mi;
    q->me = me;
    if (load_api(&q->api, err)) {
        free(q);
        return NULL;
    }
    size_t nj = (size_t)(me + mi) * n + 1, nh = (size_t)n * (n + 1) / 2 + 1;
    size_t m = (size_t)me + mi + 1;
    qp_allocs a = {err, 0};
    q->jrow = qp_take(&a, nj, sizeof(int));
    q->jcol = qp_take(&a, nj, sizeof(int));
    q->jval = qp_take(&a, nj, sizeof(double));
    q->hrow = qp_take(&a, nh, sizeof(int));
    q->hcol = qp_take(&a, nh, sizeof(int));
    q->hval = qp_take(&a, nh, sizeof(double));
    q->xl = qp_take(&a, (size_t)n, sizeof(double));
    q->xu = qp_take(&a, (size_t)n, sizeof(double));
    q->mult_l = qp_take(&a, (size_t)n, sizeof(double));
    q->mult_u = qp_take(&a, (size_t)n, sizeof(double));
    q->gl = qp_take(&a, m, sizeof(double));
    q->gu = qp_take(&a, m, sizeof(double));
    q->mult_g = qp_take(&a, m, sizeof(double));
    q->x1 = qp_take(&a, (size_t)n + 1, sizeof(double));
    q->l1 = qp_take(&a, (size_t)n + 1, sizeof(double));
    q->u1 = qp_take(&a, (size_t)n + 1, sizeof(double));
    q->g1 = qp_take(&a, m, sizeof(double));
    if (a.failed) {
        qp_ipopt_free(q);
        return NULL;
    }
    return q;
}

void qp_ipopt_free(qp_ipopt *q)
{
    if (!q) return;
    free(q->jrow);
    free(q->jcol);
    free(q->jval);
    free(q->hrow);
    free(q->hcol);
    free(q->hval);
    free(q->xl);
    free(q->xu);
    free(q->mult_l);
    free(q->mult_u);
    free(q->gl);
    free(q->gu);
    free(q->mult_g);
    free(q->x1);
    free(q->l1);
    free(q->u1);
    free(q->g1);
    free(q);
}

static Bool cb_f(Index n, Number *x, Bool new_x, Number *obj, UserDataPtr ud)
{
    (void)n;
    (void)new_x;
    *obj = tlbf_qp_objective(((qp_ipopt *)ud)->p, x);
    return isfinite(*obj);
}

static Bool cb_grad(Index n, Number *x, Bool new_x, Number *grad, UserDataPtr ud)
{
    (void)new_x;
    const tlbf_qp_problem *p = ((qp_ipopt *)ud)->p;
    qp_hmul(p, x, grad);
    if (p->f)
        for (int j = 0; j < n; ++j)
            grad[j] += p->f[j];
    return TRUE;
}

static Bool cb_g(Index n, Number *x, Bool new_x, Index m, Number *g, UserDataPtr ud)
{
    (void)new_x;
    (void)m;
    const tlbf_qp_problem *p = ((qp_ipopt *)ud)->p;
    for (int k = 0; k < p->m_eq; ++k) {
        double s = 0.0;
        for (int j = 0; j < n; ++j)
            s += p->Aeq[k + (size_t)j * p->ldaeq] * x[j];
        g[k] = s;
    }
    for (int k = 0; k < p->m_ineq; ++k) {
        double s = 0.0;
        for (int j = 0; j < n; ++j)
            s += p->A[k + (size_t)j * p->lda] * x[j];
        g[p->m_eq + k] = s;
    }
    return TRUE;
}

static Bool cb_jac(Index n, Number *x, Bool new_x, Index m, Index nele, Index *iRow, Index *jCol,
                   Number *values, UserDataPtr ud)
{
    (void)n;
    (void)x;
    (void)new_x;
    (void)m;
    qp_ipopt *q = ud;
    if (!values) {
        memcpy(iRow, q->jrow, sizeof(Index) * (size_t)nele);
        memcpy(jCol, q->jcol, sizeof(Index) * (size_t)nele);
    } else
        memcpy(values, q->jval, sizeof(Number) * (size_t)nele);
    return TRUE;
}

static Bool cb_h(Index n, Number *x, Bool new_x, Number obj_factor, Index m, Number *lambda,
                 Bool new_lambda, Index nele, Index *iRow, Index *jCol, Number *values,
                 UserDataPtr ud)
{
    (void)n;
    (void)x;
    (void)new_x;
    (void)m;
    (void)lambda;
    (void)new_lambda;
    qp_ipopt *q = ud;
    if (!values) {
        memcpy(iRow, q->hrow, sizeof(Index) * (size_t)nele);
        memcpy(jCol, q->hcol, sizeof(Index) * (size_t)nele);
    } else
        for (int k = 0; k < nele; ++k)
            values[k] = obj_factor * q->hval[k];
    return TRUE;
}

static Bool cb_iter(Index alg_mod, Index iter_count, Number obj_value, Number inf_pr, Number inf_du,
                    Number mu, Number d_norm, Number regularization_size, Number alpha_du,
                    Number alpha_pr, Index ls_trials, UserDataPtr ud)
{
    (void)alg_mod;
    (void)obj_value;
    (void)inf_pr;
    (void)inf_du;
    (void)mu;
    (void)d_norm;
    (void)regularization_size;
    (void)alpha_du;
    (void)alpha_pr;
    (void)ls_trials;
    ((qp_ipopt *)ud)->iter = iter_count;
    return TRUE;
}

/* Ipopt's integer-valued options a user may plausibly set (3.11's list).
 * The type must be known before the call: setting a Number option through
 * AddIpoptIntOption fails and makes Ipopt print, and "obj_scaling_factor=2"
 * looks like an integer. */
static int is_integer_option(const char *key)
{
    static const char *const names[] = {
        "max_iter", "print_level", "file_print_level", "acceptable_iter", "max_soc",
        "watchdog_shortened_iter_trigger", "watchdog_trial_iter_max", "max_refinement_steps",
        "min_refinement_steps", "limited_memory_max_history", "limited_memory_max_skipping",
        "max_resto_iter", "accept_after_max_steps", "max_filter_resets", "filter_reset_trigger",
        "print_frequency_iter", "num_linear_variables", "quality_function_max_section_steps",
        "mumps_permuting_scaling", "mumps_pivot_order", "mumps_scaling", "bound_mult_reset_threshold"};
    for (size_t k = 0; k < sizeof names / sizeof names[0]; ++k)
        if (!strcmp(key, names[k])) return 1;
    return 0;
}

/* "name=value": integer, number or string option */
static int add_option(const ipopt_api *api, IpoptProblem ip, const char *spec, tlbf_error *err)
{
    char key[128], val[256];
    const char *eq = strchr(spec, '=');
    if (!eq || eq == spec || (size_t)(eq - spec) >= sizeof key || strlen(eq + 1) >= sizeof val)
        return tlbf_error_set(err, TLBF_EINVAL, "ipopt option '%s' is not of the form name=value",
                              spec);
    memcpy(key, spec, (size_t)(eq - spec));
    key[eq - spec] = '\0';
    strcpy(val, eq + 1);
    char *end;
    long iv = strtol(val, &end, 10);
    Bool ok;
    if (*val && !*end && is_integer_option(key))
        ok = api->add_int(ip, key, (Int)iv);
    else {
        double dv = strtod(val, &end);
        if (*val && !*end)
            ok = api->add_num(ip, key, dv);
        else
            ok = api->add_str(ip, key, val);
    }
    if (!ok) return tlbf_error_set(err, TLBF_EINVAL, "ipopt rejected option '%s'", spec);
    return 0;
}

/* Ipopt removes a variable with lb == ub from its problem and returns no bound
 * multiplier for it: take it from stationarity (the rest of the gradient of the
 * Lagrangian), split by sign into l_lower and l_upper */
static void fixed_multipliers(const tlbf_qp_problem *p, qp_ipopt *q, tlbf_qp_solution *s)
{
    const int n = p->n;
    for (int j = 0; j < n; ++j) {
        if (!(q->xl[j] == q->xu[j])) continue;
        double r = p->f ? p->f[j] : 0.0;
        if (!p->H)
            r += s->x[j];
        else
            for (int l = 0; l < n; ++l)
                r += p->H[j + (size_t)l * p->ldh] * s->x[l];
        for (int k = 0; k < p->m_eq; ++k)
            r += p->Aeq[k + (size_t)j * p->ldaeq] * s->lambda_eq[k];
        for (int k = 0; k < p->m_ineq; ++k)
            r += p->A[k + (size_t)j * p->lda] * s->lambda_ineq[k];
        s->lambda_lower[j] = fmax(r, 0.0);
        s->lambda_upper[j] = fmax(-r, 0.0);
    }
}

/* Ipopt's return status in words (its numbers never reach the user alone) */
static const char *status_words(enum ApplicationReturnStatus st)
{
    switch (st) {
    case Solve_Succeeded: return "solved";
    case Solved_To_Acceptable_Level: return "solved to the acceptable level";
    case Infeasible_Problem_Detected: return "the problem is locally infeasible";
    case Search_Direction_Becomes_Too_Small: return "the search direction became too small";
    case Diverging_Iterates: return "the iterates diverge";
    case User_Requested_Stop: return "stopped by the callback";
    case Feasible_Point_Found: return "a feasible point was found";
    case Maximum_Iterations_Exceeded: return "the iteration limit was reached";
    case Restoration_Failed: return "the restoration phase failed";
    case Error_In_Step_Computation: return "the step computation failed";
    case Maximum_CpuTime_Exceeded: return "the CPU time limit was reached";
    case Not_Enough_Degrees_Of_Freedom:
        return "too few degrees of freedom (more equalities than variables?)";
    case Invalid_Problem_Definition: return "the problem definition is invalid";
    case Invalid_Option: return "an option is invalid";
    case Invalid_Number_Detected: return "a NaN or infinite number was found";
    case Unrecoverable_Exception: return "an unrecoverable exception occurred";
    case NonIpopt_Exception_Thrown: return "an exception was thrown outside Ipopt";
    case Insufficient_Memory: return "not enough memory";
    case Internal_Error: return "an internal error occurred";
    }
    return "an unknown status";
}

static void set_status(const tlbf_qp_workspace *w, const tlbf_qp_problem *p, tlbf_qp_solution *s,
                       enum ApplicationReturnStatus st, tlbf_error *err)
{
    switch (st) {
    case Solve_Succeeded:
    case Solved_To_Acceptable_Level: s->status = TLBF_QP_OPTIMAL; return;
    case Infeasible_Problem_Detected: s->status = TLBF_QP_INFEASIBLE; break;
    case Maximum_Iterations_Exceeded:
    case Maximum_CpuTime_Exceeded: s->status = TLBF_QP_MAXITER; break;
    case Restoration_Failed:
    case Search_Direction_Becomes_Too_Small:
        /* Ipopt gives up in the restoration phase on problems with no feasible
         * point: call it infeasible when the final point is not feasible */
        s->status = qp_primal_violation(p, s->x) > 1e3 * w->opt.feas_tol ? TLBF_QP_INFEASIBLE
                                                                         : TLBF_QP_NUMERICAL;
        break;
    default: s->status = TLBF_QP_NUMERICAL; break;
    }
    tlbf_error_set(err, s->status == TLBF_QP_INFEASIBLE ? TLBF_EINFEASIBLE : TLBF_ENUMERIC,
                   "Ipopt: %s (status %d)", status_words(st), (int)st);
}

/* One Ipopt run from s->x (the start), the objective multiplied by
 * obj_scale; x and the multipliers into s and q. */
static enum ApplicationReturnStatus ipopt_pass(tlbf_qp_workspace *w, qp_ipopt *q, int n, int m,
                                              int nj, int nh, double obj_scale, double tol,
                                              int max_iter, tlbf_qp_solution *s, int *rc_out,
                                              tlbf_error *err)
{
    const ipopt_api *api = &q->api;
    IpoptProblem ip =
        api->create(n, q->xl, q->xu, m, q->gl, q->gu, nj, nh, 0, cb_f, cb_g, cb_grad, cb_jac, cb_h);
    *rc_out = 0;
    if (!ip) {
        *rc_out = tlbf_error_set(err, TLBF_ENUMERIC, "ipopt: could not create the problem");
        return Internal_Error;
    }
    int rc = 0;
    api->add_int(ip, "print_level", 0);
    api->add_str(ip, "sb", "yes");
    api->add_str(ip, "option_file_name", "");
    api->add_str(ip, "hessian_constant", "yes");
    api->add_str(ip, "jac_c_constant", "yes");
    api->add_str(ip, "jac_d_constant", "yes");
    api->add_num(ip, "nlp_lower_bound_inf", -1e19);
    api->add_num(ip, "nlp_upper_bound_inf", 1e19);
    api->add_num(ip, "tol", tol);
    /* where Ipopt cannot reach tol (nearly determined problems), stop once it
     * has stayed within 1e-10 for ten iterations instead of running to the
     * iteration limit */
    api->add_num(ip, "acceptable_tol", tol > 1e-10 ? tol : 1e-10);
    api->add_int(ip, "acceptable_iter", 10);
    /* ... by the same measures as tol (Ipopt's acceptable defaults are far looser) */
    api->add_num(ip, "acceptable_dual_inf_tol", 1.0);
    api->add_num(ip, "acceptable_constr_viol_tol", 1e-4);
    /* the second run (tol 1e-12) also asks for complementarity in absolute
     * terms: Ipopt scales its error by the multipliers' size, which lets a
     * problem with multipliers of 1e7 keep l s near 1e-8 */
    api->add_num(ip, "compl_inf_tol", tol < 1e-10 ? 1e-12 : 1e-4);
    api->add_num(ip, "acceptable_compl_inf_tol", tol < 1e-10 ? 1e-10 : 1e-4);
    api->add_num(ip, "obj_scaling_factor", obj_scale);
    /* Ipopt relaxes every bound by 1e-8 (relative) by default, which shifts the
     * effort optimum by ~1e-7: solve the stated problem */
    api->add_num(ip, "bound_relax_factor", 0.0);
    if (max_iter > 0) api->add_int(ip, "max_iter", max_iter);
    for (int k = 0; k < w->opt.n_ipopt_options && !rc; ++k)
        rc = add_option(api, ip, w->opt.ipopt_options[k], err);
    if (rc) {
        api->free_problem(ip);
        *rc_out = rc;
        return Invalid_Option;
    }
    api->set_callback(ip, cb_iter);
    double obj = 0.0;
    enum ApplicationReturnStatus st =
        api->solve(ip, s->x, NULL, &obj, q->mult_g, q->mult_l, q->mult_u, q);
    api->free_problem(ip);
    return st;
}

/* Ipopt's multipliers into s, in quadprog's convention. */
static void read_multipliers(const tlbf_qp_problem *p, qp_ipopt *q, tlbf_qp_solution *s)
{
    const int n = p->n, me = p->m_eq, mi = p->m_ineq;
    for (int k = 0; k < me; ++k)
        s->lambda_eq[k] = q->mult_g[k];
    for (int k = 0; k < mi; ++k)
        s->lambda_ineq[k] = q->mult_g[me + k];
    for (int j = 0; j < n; ++j) {
        s->lambda_lower[j] = q->xl[j] > -1e19 ? q->mult_l[j] : 0.0;
        s->lambda_upper[j] = q->xu[j] < 1e19 ? q->mult_u[j] : 0.0;
    }
    fixed_multipliers(p, q, s);
}

int qp_ipopt_solve(tlbf_qp_workspace *w, const tlbf_qp_problem *p, tlbf_qp_solution *s,
                   tlbf_error *err)
{
    qp_ipopt *q = w->ipopt;
    const int n = p->n, me = p->m_eq, mi = p->m_ineq, m = me + mi;
    q->p = p;
    q->iter = 0;
    /* structure */
    int nj = 0;
    for (int k = 0; k < me; ++k)
        for (int j = 0; j < n; ++j) {
            double a = p->Aeq[k + (size_t)j * p->ldaeq];
            if (a != 0.0) {
                q->jrow[nj] = k;
                q->jcol[nj] = j;
                q->jval[nj++] = a;
            }
        }
    for (int k = 0; k < mi; ++k)
        for (int j = 0; j < n; ++j) {
            double a = p->A[k + (size_t)j * p->lda];
            if (a != 0.0) {
                q->jrow[nj] = me + k;
                q->jcol[nj] = j;
                q->jval[nj++] = a;
            }
        }
    int nh = 0;
    for (int j = 0; j < n; ++j)
        for (int i = j; i < n; ++i) {
            double h = p->H ? p->H[i + (size_t)j * p->ldh] : (i == j);
            if (h != 0.0) {
                q->hrow[nh] = i;
                q->hcol[nh] = j;
                q->hval[nh++] = h;
            }
        }
    for (int j = 0; j < n; ++j) {
        q->xl[j] = p->lb && isfinite(p->lb[j]) ? p->lb[j] : -1e20;
        q->xu[j] = p->ub && isfinite(p->ub[j]) ? p->ub[j] : 1e20;
        /* Ipopt reads |bound| >= 1e19 as infinite (and misbehaves on a finite
         * one beyond it): say so rather than solve another problem */
        if ((fabs(q->xl[j]) >= 1e19 && q->xl[j] != -1e20) ||
            (fabs(q->xu[j]) >= 1e19 && q->xu[j] != 1e20))
            return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                                  "Ipopt treats bounds beyond 1e19 as infinite, but x[%d] has "
                                  "bounds [%g, %g]",
                                  j, p->lb ? p->lb[j] : -INFINITY, p->ub ? p->ub[j] : INFINITY);
    }
    for (int k = 0; k < mi; ++k)
        if (fabs(p->b[k]) >= 1e19)
            return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                                  "Ipopt treats bounds beyond 1e19 as infinite, but b[%d] = %g", k,
                                  p->b[k]);
    for (int k = 0; k < me; ++k)
        q->gl[k] = q->gu[k] = p->beq[k];
    for (int k = 0; k < mi; ++k) {
        q->gl[me + k] = -1e20;
        q->gu[me + k] = p->b[k];
    }
    int rc = 0, iterations = 0;
    /* start: the warm-start x if given, else the box centre (or 0) */
    for (int j = 0; j < n; ++j) {
        double l = q->xl[j], u = q->xu[j], x0;
        if (w->opt.x0)
            x0 = w->opt.x0[j];
        else if (l > -1e19 && u < 1e19)
            x0 = 0.5 * (l + u);
        else if (l > -1e19)
            x0 = l + 1.0;
        else if (u < 1e19)
            x0 = u - 1.0;
        else
            x0 = 0.0;
        s->x[j] = x0;
    }
    const double tol = w->opt.tol > 0 ? w->opt.tol : 1e-10;
    enum ApplicationReturnStatus st = ipopt_pass(w, q, n, m, nj, nh, 1.0, tol, w->opt.max_iter, s, &rc, err);
    if (rc) return rc;
    iterations = q->iter;
    read_multipliers(p, q, s);
    /* Ipopt's tol is absolute in the objective's units and its error is scaled
     * by the multipliers' size, so an answer can pass it and still sit 1e-9
     * (relative) from the optimum. Where the relative certificate is not yet
     * at 1e-10, or the objective is far from 1, solve again from there with
     * the objective scaled to order one and tol 1e-12, and keep whichever
     * answer has the better certificate (docs/qp.md, "Ipopt's tuning"). Not
     * as the first run: on nearly determined problems Ipopt cannot bring its
     * dual error to 1e-12 and wanders. Setting opt.tol turns this off. */
    double obj1 = tlbf_qp_objective(p, s->x);
    tlbf_qp_kkt_check(p, s, &s->kkt);
    const double kkt1 = tlbf_qp_kkt_max(&s->kkt);
    const int far = isfinite(obj1) && obj1 != 0.0 && (fabs(obj1) < 1e-2 || fabs(obj1) > 1e2);
    const int again = (st == Solve_Succeeded || st == Solved_To_Acceptable_Level) &&
                      (far || !(kkt1 <= 1e-10)) && !w->opt.tol;
    if (again) {
        memcpy(q->x1, s->x, sizeof(double) * (size_t)n);
        memcpy(q->l1, q->mult_l, sizeof(double) * (size_t)n);
        memcpy(q->u1, q->mult_u, sizeof(double) * (size_t)n);
        memcpy(q->g1, q->mult_g, sizeof(double) * (size_t)m);
        enum ApplicationReturnStatus st2 =
            ipopt_pass(w, q, n, m, nj, nh, far ? 1.0 / fabs(obj1) : 1.0, 1e-12,
                       w->opt.max_iter > 0 ? w->opt.max_iter : 200, s, &rc, err);
        if (rc) return rc;
        iterations += q->iter;
        read_multipliers(p, q, s);
        tlbf_qp_kkt_check(p, s, &s->kkt);
        if ((st2 == Solve_Succeeded || st2 == Solved_To_Acceptable_Level) &&
            tlbf_qp_kkt_max(&s->kkt) <= kkt1)
            st = st2;
        else { /* keep the first answer: the second run did not improve on it */
            memcpy(s->x, q->x1, sizeof(double) * (size_t)n);
            memcpy(q->mult_l, q->l1, sizeof(double) * (size_t)n);
            memcpy(q->mult_u, q->u1, sizeof(double) * (size_t)n);
            memcpy(q->mult_g, q->g1, sizeof(double) * (size_t)m);
            read_multipliers(p, q, s);
        }
    }
    q->iter = iterations;
    s->iterations = q->iter;
    /* working set: constraints whose multiplier dominates the slack */
    for (int i = 0; i < qp_mall(p); ++i) {
        if (!qp_con_exists(p, i)) continue;
        double sl = qp_con_dot(p, i, s->x) - qp_con_h(p, i);
        s->working_set[i] = *qp_con_mult(s, p, i) > fabs(sl);
    }
    set_status(w, p, s, st, err);
    return 0;
}
