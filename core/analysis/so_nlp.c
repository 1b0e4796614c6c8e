/* so_nlp.c - static optimization with an activation exponent P != 2:
 * minimize sum |x_i|^P s.t. Aeq x = beq, lb <= x <= ub, through Ipopt's C
 * interface with the exact (diagonal) Hessian (docs/static-optimization.md).
 * OpenSim solves every P this way (SimTK::Optimizer's InteriorPoint, i.e.
 * Ipopt). The QP layer's Ipopt path takes only quadratic objectives, so this
 * file drives Ipopt itself.
 *
 * As core/qp/qp_ipopt.c explains, Simbody's SimTKmath embeds an old Ipopt
 * that exports the same C names; the interface is therefore resolved in
 * Debian's libipopt.so.1 by dlsym (the same few lines as there: that loader
 * is private to core/qp). */
#define _POSIX_C_SOURCE 200809L
#include "so_internal.h"

#include <IpStdCInterface.h>
#include <dlfcn.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef IpoptProblem (*create_fn)(Index, Number *, Number *, Index, Number *, Number *, Index,
                                  Index, Index, Eval_F_CB, Eval_G_CB, Eval_Grad_F_CB, Eval_Jac_G_CB,
                                  Eval_H_CB);
typedef enum ApplicationReturnStatus (*solve_fn)(IpoptProblem, Number *, Number *, Number *,
                                                 Number *, Number *, Number *, UserDataPtr);

struct so_nlp {
    create_fn create;
    void (*free_problem)(IpoptProblem);
    Bool (*add_str)(IpoptProblem, char *, char *);
    Bool (*add_num)(IpoptProblem, char *, Number);
    Bool (*add_int)(IpoptProblem, char *, Int);
    solve_fn solve;
    int nx, m;
    double P;
    const double *Aeq, *beq;
    double *xl, *xu, *g, *mult_g, *mult_l, *mult_u;
};

static int lookup(void *h, const char *name, void *fp, size_t size, tlbf_error *err)
{
    void *sym = dlsym(h, name);
    if (!sym)
        return tlbf_error_set(err, TLBF_EUNSUPPORTED, "ipopt: symbol %s not found in libipopt",
                              name);
    memcpy(fp, &sym, size);
    return TLBF_OK;
}

static int load(so_nlp *q, tlbf_error *err)
{
    void *h = dlopen("libipopt.so.1", RTLD_NOW | RTLD_LOCAL);
    if (!h) h = dlopen("libipopt.so", RTLD_NOW | RTLD_LOCAL);
    if (!h)
        return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                              "ipopt: cannot load libipopt.so.1 (install coinor-libipopt1v5): %s",
                              dlerror());
    int rc = lookup(h, "CreateIpoptProblem", &q->create, sizeof q->create, err);
    if (!rc) rc = lookup(h, "FreeIpoptProblem", &q->free_problem, sizeof q->free_problem, err);
    if (!rc) rc = lookup(h, "AddIpoptStrOption", &q->add_str, sizeof q->add_str, err);
    if (!rc) rc = lookup(h, "AddIpoptNumOption", &q->add_num, sizeof q->add_num, err);
    if (!rc) rc = lookup(h, "AddIpoptIntOption", &q->add_int, sizeof q->add_int, err);
    if (!rc) rc = lookup(h, "IpoptSolve", &q->solve, sizeof q->solve, err);
    return rc; /* the handle stays open for the process, as in core/qp */
}

int so_nlp_create(int nx, int m, so_nlp **out, tlbf_error *err)
{
    so_nlp *q = calloc(1, sizeof *q);
    if (!q) return tlbf_error_set(err, TLBF_ENOMEM, "static optimization: out of memory");
    q->nx = nx;
    q->m = m;
    size_t a = (size_t)nx + 1, b = (size_t)m + 1;
    q->xl = calloc(a, sizeof *q->xl);
    q->xu = calloc(a, sizeof *q->xu);
    q->mult_l = calloc(a, sizeof *q->mult_l);
    q->mult_u = calloc(a, sizeof *q->mult_u);
    q->g = calloc(b, sizeof *q->g);
    q->mult_g = calloc(b, sizeof *q->mult_g);
    int rc = q->xl && q->xu && q->mult_l && q->mult_u && q->g && q->mult_g
        ? load(q, err)
        : tlbf_error_set(err, TLBF_ENOMEM, "static optimization: out of memory");
    if (rc) {
        so_nlp_free(q);
        return rc;
    }
    *out = q;
    return TLBF_OK;
}

void so_nlp_free(so_nlp *q)
{
    if (!q) return;
    free(q->xl);
    free(q->xu);
    free(q->mult_l);
    free(q->mult_u);
    free(q->g);
    free(q->mult_g);
    free(q);
}

/* |x|^(P-2) grows without bound at 0 for P < 2: the Hessian is taken at
 * |x| >= this floor. */
#define SO_NLP_ABS_FLOOR 1e-10

static Bool eval_f(Index n, Number *x, Bool new_x, Number *f, UserDataPtr u)
{
    (void)new_x;
    const so_nlp *q = u;
    double s = 0.0;
    for (Index i = 0; i < n; ++i)
        s += pow(fabs(x[i]), q->P);
    *f = s;
    return 1;
}

static Bool eval_grad_f(Index n, Number *x, Bool new_x, Number *g, UserDataPtr u)
{
    (void)new_x;
    const so_nlp *q = u;
    for (Index i = 0; i < n; ++i)
        g[i] = q->P * pow(fabs(x[i]), q->P - 1.0) * (x[i] < 0 ? -1.0 : 1.0);
    return 1;
}

static Bool eval_g(Index n, Number *x, Bool new_x, Index m, Number *g, UserDataPtr u)
{
    (void)new_x;
    const so_nlp *q = u;
    for (Index k = 0; k < m; ++k) {
        double s = 0.0;
        for (Index i = 0; i < n; ++i)
            s += q->Aeq[k + (size_t)m * i] * x[i];
        g[k] = s;
    }
    return 1;
}

/* dense Jacobian, column by column */
static Bool eval_jac_g(Index n, Number *x, Bool new_x, Index m, Index nele, Index *irow,
                       Index *jcol, Number *values, UserDataPtr u)
{
    (void)x;
    (void)new_x;
    (void)nele;
    const so_nlp *q = u;
    for (Index i = 0; i < n; ++i)
        for (Index k = 0; k < m; ++k) {
            const size_t at = (size_t)i * m + k;
            if (values)
                values[at] = q->Aeq[k + (size_t)m * i];
            else {
                irow[at] = k;
                jcol[at] = i;
            }
        }
    return 1;
}

static Bool eval_h(Index n, Number *x, Bool new_x, Number obj_factor, Index m, Number *lambda,
                   Bool new_lambda, Index nele, Index *irow, Index *jcol, Number *values,
                   UserDataPtr u)
{
    (void)new_x;
    (void)m;
    (void)lambda;
    (void)new_lambda;
    (void)nele;
    const so_nlp *q = u;
    for (Index i = 0; i < n; ++i) {
        if (!values) {
            irow[i] = jcol[i] = i;
            continue;
        }
        double ax = fmax(fabs(x[i]), SO_NLP_ABS_FLOOR);
        values[i] = obj_factor * q->P * (q->P - 1.0) * pow(ax, q->P - 2.0);
    }
    return 1;
}

static tlbf_qp_status status_of(enum ApplicationReturnStatus s)
{
    switch (s) {
    case Solve_Succeeded: return TLBF_QP_OPTIMAL;
    case Solved_To_Acceptable_Level: return TLBF_QP_INACCURATE;
    case Infeasible_Problem_Detected: return TLBF_QP_INFEASIBLE;
    case Maximum_Iterations_Exceeded: return TLBF_QP_MAXITER;
    default: return TLBF_QP_NUMERICAL;
    }
}

static void set_options(so_nlp *q, IpoptProblem p, double obj_scale)
{
    q->add_int(p, "print_level", 0);
    q->add_str(p, "sb", "yes");
    q->add_str(p, "option_file_name", "");
    q->add_num(p, "tol", 1e-12);
    /* Ipopt's default is 1e-4 in absolute units, loose for objectives of 1e-4 */
    q->add_num(p, "compl_inf_tol", 1e-12);
    q->add_num(p, "bound_relax_factor", 0.0); /* the stated bounds, as core/qp */
    q->add_num(p, "obj_scaling_factor", obj_scale);
    q->add_int(p, "max_iter", 3000);
    q->add_str(p, "jac_c_constant", "yes");
    q->add_str(p, "mu_strategy", "adaptive");
}

/* One Ipopt run from x with the objective times obj_scale. */
static enum ApplicationReturnStatus run_ipopt(so_nlp *q, double obj_scale, double *x,
                                              int *status_rc, tlbf_error *err)
{
    IpoptProblem p = q->create(q->nx, q->xl, q->xu, q->m, q->g, q->g, q->nx * q->m, q->nx, 0,
                               eval_f, eval_g, eval_grad_f, eval_jac_g, eval_h);
    *status_rc = 0;
    if (!p) {
        *status_rc = tlbf_error_set(err, TLBF_ENOMEM, "ipopt: cannot create the problem");
        return Internal_Error;
    }
    set_options(q, p, obj_scale);
    double obj = 0.0;
    enum ApplicationReturnStatus s = q->solve(p, x, NULL, &obj, q->mult_g, q->mult_l, q->mult_u, q);
    q->free_problem(p);
    return s;
}

int so_nlp_solve(so_nlp *q, double exponent, const double *Aeq, const double *beq, const double *lb,
                 const double *ub, double *x, int *iterations, tlbf_qp_status *status,
                 tlbf_error *err)
{
    q->P = exponent;
    q->Aeq = Aeq;
    q->beq = beq;
    for (int i = 0; i < q->nx; ++i) {
        q->xl[i] = isfinite(lb[i]) ? lb[i] : -2e19;
        q->xu[i] = isfinite(ub[i]) ? ub[i] : 2e19;
        /* an interior start: Ipopt moves it inside the bounds anyway */
        x[i] = isfinite(lb[i]) && isfinite(ub[i]) ? 0.5 * (lb[i] + ub[i]) : 0.0;
        if (lb[i] == 0.0 && ub[i] == 1.0) x[i] = 0.01;
    }
    memcpy(q->g, beq, (size_t)q->m * sizeof *q->g); /* g_L = g_U = beq */
    int rc;
    enum ApplicationReturnStatus s = run_ipopt(q, 1.0, x, &rc, err);
    if (rc) return rc;
    /* Ipopt's stationarity is absolute in the objective's units, and
     * sum a^P of a frame is often 1e-4: solve again from there with the
     * objective scaled to one (as core/qp does for P = 2), which takes the
     * relative first-order error from 3.5e-6 to 7e-12 on arm26 (test_so). */
    double f = 0.0;
    eval_f(q->nx, x, 1, &f, q);
    if ((s == Solve_Succeeded || s == Solved_To_Acceptable_Level) && f > 0.0 && isfinite(f) &&
        (f < 1e-2 || f > 1e2)) {
        enum ApplicationReturnStatus s2 = run_ipopt(q, 1.0 / f, x, &rc, err);
        if (rc) return rc;
        s = s2;
    }
    *iterations = 0;
    *status = status_of(s);
    if (*status == TLBF_QP_INFEASIBLE)
        return tlbf_error_set(err, TLBF_EINFEASIBLE,
                              "ipopt: the equality has no point within the bounds");
    if (*status == TLBF_QP_NUMERICAL)
        return tlbf_error_set(err, TLBF_ENUMERIC, "ipopt: solve failed (status %d)", (int)s);
    return TLBF_OK;
}
