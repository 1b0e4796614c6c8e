/* control.c - constraint-consistent operational-space algebra and the
 * torque-actuated control law with passive joints (docs/math.md sec. 2-5).
 *
 * Hand-written because no packaged library offers the constrained
 * task-space quantities (Simbody's example TaskSpace class ignores
 * constraints); every factorization and product is LAPACK/CBLAS (OpenBLAS).
 * The LAPACKE *_work entry points are used throughout: for column-major
 * input they call LAPACK directly, with no NaN scan and no allocation, so a
 * compute/law pair allocates nothing. */
#include "tlbf_control.h"

#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define IDX(i, j, ld) ((size_t)(i) + (size_t)(j) * (size_t)(ld))

typedef struct control_priv {
    double *LM;       /* n x n   Cholesky factor of M (lower) */
    double *Phi;      /* mc x n  copy of Phi */
    double *J;        /* k x n   copy of J */
    double *MiPhiT;   /* n x mc  M^-1 Phi^T */
    double *APhi;     /* mc x mc Cholesky factor of Phi M^-1 Phi^T */
    double *MiJT;     /* n x k   M^-1 J^T */
    double *Y;        /* n x k   M^-1 Theta^T J^T */
    double *Ac;       /* k x k   Cholesky factor of J M^-1 Theta^T J^T */
    double *Au;       /* k x k   Cholesky factor of J M^-1 J^T */
    double *T;        /* max(mc,k) x n scratch (transposed right-hand sides) */
    double *NN;       /* n x n scratch */
    double *JPhibar;  /* k x mc */
    double *jdc;      /* k       Jdot u - J Phibar Phidot u */
    double *vn;       /* n scratch */
    double *vm;       /* mc scratch */
    double *con_work; /* 3 * max(n, mc, k, np) */
    int *con_iwork;   /* max(n, mc, k, np) */
    /* passive solve */
    int *pidx;   /* np */
    double *B;   /* np x mc   S_p Phi^T (factored in place) */
    double *BBt; /* np x np */
    int *ipiv;   /* max(np, mc) */
    double *rhs; /* max(np, n + mc) */
    double *A;   /* np x (n + mc)  (np > mc) */
    double *sv;  /* min(np, n + mc) singular values */
    double *ls_work;
    int ls_lwork;
    int *ls_iwork;
    int con_size;
} control_priv;

static void *xcalloc(size_t count, size_t size, int *failed)
{
    if (count == 0) count = 1;
    void *p = calloc(count, size);
    if (!p) *failed = 1;
    return p;
}

static void free_passive(control_priv *w)
{
    free(w->pidx);
    free(w->B);
    free(w->BBt);
    free(w->ipiv);
    free(w->rhs);
    free(w->A);
    free(w->sv);
    free(w->ls_work);
    free(w->ls_iwork);
    w->pidx = NULL;
    w->B = w->BBt = w->rhs = w->A = w->sv = w->ls_work = NULL;
    w->ipiv = w->ls_iwork = NULL;
    w->ls_lwork = 0;
}

void tlbf_control_free(tlbf_control *c)
{
    if (!c) return;
    control_priv *w = c->priv;
    if (w) {
        free(w->LM);
        free(w->Phi);
        free(w->J);
        free(w->MiPhiT);
        free(w->APhi);
        free(w->MiJT);
        free(w->Y);
        free(w->Ac);
        free(w->Au);
        free(w->T);
        free(w->NN);
        free(w->JPhibar);
        free(w->jdc);
        free(w->vn);
        free(w->vm);
        free(w->con_work);
        free(w->con_iwork);
        free_passive(w);
        free(w);
    }
    free(c->Lambda_Phi);
    free(c->Phibar);
    free(c->Theta);
    free(c->alpha);
    free(c->rho);
    free(c->Jc);
    free(c->Lambda_c);
    free(c->Jbar_c);
    free(c->mu_c);
    free(c->p_c);
    free(c->NcT);
    free(c->Lambda);
    free(c->Jbar);
    free(c->mu);
    free(c->p);
    free(c->NT);
    free(c->Fc);
    free(c->Gamma_par);
    free(c->nu);
    free(c->tau);
    free(c->lambda);
    free(c->tau0_used);
    free(c);
}

static int imax(int a, int b)
{
    return a > b ? a : b;
}

int tlbf_control_alloc(int n, int mc, int k, tlbf_control **out, tlbf_error *err)
{
    if (!out) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_control_alloc: NULL output");
    *out = NULL;
    if (n < 1 || mc < 0 || k < 1 || mc >= n || k > n)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "tlbf_control_alloc: need n >= 1, 0 <= mc < n, 1 <= k <= n "
                              "(got n=%d, mc=%d, k=%d)",
                              n, mc, k);
    int f = 0;
    tlbf_control *c = xcalloc(1, sizeof *c, &f);
    if (!c) return tlbf_error_set(err, TLBF_ENOMEM, "tlbf_control_alloc: out of memory");
    control_priv *w = xcalloc(1, sizeof *w, &f);
    c->priv = w;
    c->n = n;
    c->mc = mc;
    c->k = k;
    c->np = 0;
    c->rank_tol = 1e-11;
    size_t N = (size_t)n, MC = (size_t)mc, K = (size_t)k;
    if (w) {
        c->Lambda_Phi = xcalloc(MC * MC, sizeof(double), &f);
        c->Phibar = xcalloc(N * MC, sizeof(double), &f);
        c->Theta = xcalloc(N * N, sizeof(double), &f);
        c->alpha = xcalloc(MC, sizeof(double), &f);
        c->rho = xcalloc(MC, sizeof(double), &f);
        c->Jc = xcalloc(K * N, sizeof(double), &f);
        c->Lambda_c = xcalloc(K * K, sizeof(double), &f);
        c->Jbar_c = xcalloc(N * K, sizeof(double), &f);
        c->mu_c = xcalloc(K, sizeof(double), &f);
        c->p_c = xcalloc(K, sizeof(double), &f);
        c->NcT = xcalloc(N * N, sizeof(double), &f);
        c->Lambda = xcalloc(K * K, sizeof(double), &f);
        c->Jbar = xcalloc(N * K, sizeof(double), &f);
        c->mu = xcalloc(K, sizeof(double), &f);
        c->p = xcalloc(K, sizeof(double), &f);
        c->NT = xcalloc(N * N, sizeof(double), &f);
        c->Fc = xcalloc(K, sizeof(double), &f);
        c->Gamma_par = xcalloc(N, sizeof(double), &f);
        c->nu = xcalloc(MC, sizeof(double), &f);
        c->tau = xcalloc(N, sizeof(double), &f);
        c->lambda = xcalloc(MC, sizeof(double), &f);
        c->tau0_used = xcalloc(N, sizeof(double), &f);
        w->LM = xcalloc(N * N, sizeof(double), &f);
        w->Phi = xcalloc(MC * N, sizeof(double), &f);
        w->J = xcalloc(K * N, sizeof(double), &f);
        w->MiPhiT = xcalloc(N * MC, sizeof(double), &f);
        w->APhi = xcalloc(MC * MC, sizeof(double), &f);
        w->MiJT = xcalloc(N * K, sizeof(double), &f);
        w->Y = xcalloc(N * K, sizeof(double), &f);
        w->Ac = xcalloc(K * K, sizeof(double), &f);
        w->Au = xcalloc(K * K, sizeof(double), &f);
        w->T = xcalloc((size_t)imax(mc, k) * N, sizeof(double), &f);
        w->NN = xcalloc(N * N, sizeof(double), &f);
        w->JPhibar = xcalloc(K * MC, sizeof(double), &f);
        w->jdc = xcalloc(K, sizeof(double), &f);
        w->vn = xcalloc(N, sizeof(double), &f);
        w->vm = xcalloc(MC, sizeof(double), &f);
        w->con_size = imax(imax(n, mc), k);
        w->con_work = xcalloc(3 * (size_t)w->con_size, sizeof(double), &f);
        w->con_iwork = xcalloc((size_t)w->con_size, sizeof(int), &f);
    }
    if (f || !w) {
        tlbf_control_free(c);
        return tlbf_error_set(err, TLBF_ENOMEM, "tlbf_control_alloc: out of memory");
    }
    *out = c;
    return TLBF_OK;
}

int tlbf_control_set_passive(tlbf_control *c, int np, const int *idx, tlbf_error *err)
{
    if (!c) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_control_set_passive: NULL workspace");
    control_priv *w = c->priv;
    if (np < 0 || np >= c->n || (np > 0 && !idx))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "tlbf_control_set_passive: %d passive coordinates for n = %d", np,
                              c->n);
    for (int i = 0; i < np; ++i) {
        if (idx[i] < 0 || idx[i] >= c->n)
            return tlbf_error_set(
                err, TLBF_EINVAL,
                "tlbf_control_set_passive: passive coordinate index %d out of range "
                "0..%d",
                idx[i], c->n - 1);
        for (int j = 0; j < i; ++j)
            if (idx[j] == idx[i])
                return tlbf_error_set(err, TLBF_EINVAL,
                                      "tlbf_control_set_passive: coordinate %d listed twice",
                                      idx[i]);
    }
    free_passive(w);
    c->np = 0;
    if (np == 0) return TLBF_OK;
    int f = 0;
    int n = c->n, mc = c->mc;
    size_t NP = (size_t)np, MC = (size_t)mc;
    w->pidx = xcalloc(NP, sizeof(int), &f);
    w->B = xcalloc(NP * MC, sizeof(double), &f);
    w->BBt = xcalloc(NP * NP, sizeof(double), &f);
    w->ipiv = xcalloc((size_t)imax(np, mc), sizeof(int), &f);
    w->rhs = xcalloc((size_t)imax(np, n + mc), sizeof(double), &f);
    if (np > mc) {
        int cols = n + mc;
        int mn = np < cols ? np : cols;
        w->A = xcalloc(NP * (size_t)cols, sizeof(double), &f);
        w->sv = xcalloc((size_t)mn, sizeof(double), &f);
        if (!f) {
            double wq = 0;
            lapack_int iwq = 0, rank = 0;
            lapack_int info =
                LAPACKE_dgelsd_work(LAPACK_COL_MAJOR, np, cols, 1, w->A, np, w->rhs, imax(np, cols),
                                    w->sv, 1e-12, &rank, &wq, -1, &iwq);
            if (info != 0) {
                free_passive(w);
                return tlbf_error_set(
                    err, TLBF_ENUMERIC,
                    "tlbf_control_set_passive: LAPACK dgelsd workspace query failed (%d)",
                    (int)info);
            }
            w->ls_lwork = (int)wq + 1;
            w->ls_work = xcalloc((size_t)w->ls_lwork, sizeof(double), &f);
            w->ls_iwork = xcalloc((size_t)imax(iwq, 1), sizeof(int), &f);
        }
    }
    if (f) {
        free_passive(w);
        return tlbf_error_set(err, TLBF_ENOMEM, "tlbf_control_set_passive: out of memory");
    }
    memcpy(w->pidx, idx, NP * sizeof(int));
    c->np = np;
    return TLBF_OK;
}

/* Fill the upper triangle of a symmetric n x n matrix from its lower one. */
static void sym_from_lower(int n, double *A)
{
    for (int j = 0; j < n; ++j)
        for (int i = j + 1; i < n; ++i)
            A[IDX(j, i, n)] = A[IDX(i, j, n)];
}

/* A <- (A + A^T) / 2 */
static void symmetrize(int n, double *A)
{
    for (int j = 0; j < n; ++j)
        for (int i = j + 1; i < n; ++i) {
            double v = 0.5 * (A[IDX(i, j, n)] + A[IDX(j, i, n)]);
            A[IDX(i, j, n)] = A[IDX(j, i, n)] = v;
        }
}

static double norm1_sym(int n, const double *A)
{
    double best = 0;
    for (int j = 0; j < n; ++j) {
        double s = 0;
        for (int i = 0; i < n; ++i)
            s += fabs(A[IDX(i, j, n)]);
        if (s > best) best = s;
    }
    return best;
}

/* Cholesky-factor the SPD matrix A (n x n, lower) and estimate its reciprocal
 * condition. The cheap estimate is the pivot ratio min L_ii^2 / max A_ii (a
 * rank-deficient Gram matrix leaves a pivot at rounding level); only when that
 * is below 1e-6 is LAPACK's dpocon estimate computed (it costs as much as the
 * rest of the factorization at these sizes). Returns 0, or 1 when the
 * factorization fails. */
static int chol_rcond(control_priv *w, int n, double *A, double *rcond)
{
    double anorm = norm1_sym(n, A), dmax = 0;
    *rcond = 0;
    if (!(anorm > 0) || !isfinite(anorm)) return 1;
    for (int i = 0; i < n; ++i)
        dmax = fmax(dmax, A[IDX(i, i, n)]);
    lapack_int info = LAPACKE_dpotrf_work(LAPACK_COL_MAJOR, 'L', n, A, n);
    if (info != 0) return 1;
    double pmin = INFINITY;
    for (int i = 0; i < n; ++i)
        pmin = fmin(pmin, A[IDX(i, i, n)] * A[IDX(i, i, n)]);
    *rcond = pmin / dmax;
    if (*rcond < 1e-6) {
        info = LAPACKE_dpocon_work(LAPACK_COL_MAJOR, 'L', n, A, n, anorm, rcond, w->con_work,
                                   w->con_iwork);
        if (info != 0) return 1;
    }
    return 0;
}

/* Inverse of an SPD matrix from its Cholesky factor F (lower): dst = A^-1. */
static void chol_inverse(int n, const double *F, double *dst)
{
    memcpy(dst, F, (size_t)n * (size_t)n * sizeof(double));
    LAPACKE_dpotri_work(LAPACK_COL_MAJOR, 'L', n, dst, n);
    sym_from_lower(n, dst);
}

/* dst (cols x rows) = src^T (src is rows x cols) */
static void transpose(int rows, int cols, const double *src, double *dst)
{
    for (int j = 0; j < cols; ++j)
        for (int i = 0; i < rows; ++i)
            dst[IDX(j, i, cols)] = src[IDX(i, j, rows)];
}

int tlbf_control_compute(tlbf_control *c, const double *M, const double *b, const double *g,
                         const double *Phi, const double *Phidot_u, const double *J,
                         const double *Jdot_u, tlbf_error *err)
{
    control_priv *w = c->priv;
    const int n = c->n, mc = c->mc, k = c->k;
    const size_t N = (size_t)n;
    if (!M || !b || !g || !J || !Jdot_u || (mc > 0 && (!Phi || !Phidot_u)))
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_control_compute: NULL input");
    if (!tlbf_all_finite(M, N * N) || !tlbf_all_finite(b, N) || !tlbf_all_finite(g, N) ||
        !tlbf_all_finite(J, (size_t)k * N) || !tlbf_all_finite(Jdot_u, (size_t)k) ||
        (mc > 0 &&
         (!tlbf_all_finite(Phi, (size_t)mc * N) || !tlbf_all_finite(Phidot_u, (size_t)mc))))
        return tlbf_error_set(err, TLBF_ENUMERIC,
                              "tlbf_control_compute: non-finite entry in M, b, g, Phi, Phidot u, J "
                              "or Jdot u (the simulation has probably diverged)");

    /* M = L L^T */
    memcpy(w->LM, M, N * N * sizeof(double));
    if (LAPACKE_dpotrf_work(LAPACK_COL_MAJOR, 'L', n, w->LM, n) != 0)
        return tlbf_error_set(err, TLBF_ENUMERIC,
                              "tlbf_control_compute: the mass matrix is not positive definite "
                              "(a massless body or a singular configuration?)");
    memcpy(w->J, J, (size_t)k * N * sizeof(double));

    /* ---- constraint space (MATH 2) */
    memset(c->Theta, 0, N * N * sizeof(double));
    for (int i = 0; i < n; ++i)
        c->Theta[IDX(i, i, n)] = 1.0;
    if (mc > 0) {
        memcpy(w->Phi, Phi, (size_t)mc * N * sizeof(double));
        transpose(mc, n, Phi, w->MiPhiT);
        LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', n, mc, w->LM, n, w->MiPhiT, n);
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, mc, mc, n, 1.0, Phi, mc, w->MiPhiT,
                    n, 0.0, w->APhi, mc);
        symmetrize(mc, w->APhi);
        if (chol_rcond(w, mc, w->APhi, &c->rcond_Phi) || c->rcond_Phi < c->rank_tol)
            return tlbf_error_set(err, TLBF_ERANK,
                                  "tlbf_control_compute: the constraint Jacobian Phi (%d x %d) is "
                                  "rank-deficient (rcond of Phi M^-1 Phi^T = %.3g): redundant or "
                                  "conflicting constraints",
                                  mc, n, c->rcond_Phi);
        chol_inverse(mc, w->APhi, c->Lambda_Phi);
        /* Phibar^T = (Phi M^-1 Phi^T)^-1 (M^-1 Phi^T)^T, a solve, not an inverse */
        transpose(n, mc, w->MiPhiT, w->T);
        LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', mc, n, w->APhi, mc, w->T, mc);
        transpose(mc, n, w->T, c->Phibar);
        /* Theta = I - Phibar Phi */
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, n, n, mc, -1.0, c->Phibar, n, Phi,
                    mc, 1.0, c->Theta, n);
        /* alpha = Phibar^T b - Lambda_Phi Phidot u ; rho = Phibar^T g */
        cblas_dgemv(CblasColMajor, CblasTrans, n, mc, 1.0, c->Phibar, n, b, 1, 0.0, c->alpha, 1);
        cblas_dsymv(CblasColMajor, CblasLower, mc, -1.0, c->Lambda_Phi, mc, Phidot_u, 1, 1.0,
                    c->alpha, 1);
        cblas_dgemv(CblasColMajor, CblasTrans, n, mc, 1.0, c->Phibar, n, g, 1, 0.0, c->rho, 1);
    } else {
        c->rcond_Phi = 1.0;
    }

    /* ---- constrained task space (MATH 4) */
    /* Jc = J Theta = J - (J Phibar) Phi */
    memcpy(c->Jc, J, (size_t)k * N * sizeof(double));
    if (mc > 0) {
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, k, mc, n, 1.0, J, k, c->Phibar, n,
                    0.0, w->JPhibar, k);
        cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, k, n, mc, -1.0, w->JPhibar, k, Phi,
                    mc, 1.0, c->Jc, k);
    }
    /* M^-1 J^T */
    transpose(k, n, J, w->MiJT);
    LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', n, k, w->LM, n, w->MiJT, n);
    /* Y = Theta M^-1 J^T = M^-1 Theta^T J^T */
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, n, k, n, 1.0, c->Theta, n, w->MiJT, n,
                0.0, w->Y, n);
    /* J M^-1 Theta^T J^T */
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, k, k, n, 1.0, J, k, w->Y, n, 0.0, w->Ac,
                k);
    symmetrize(k, w->Ac);
    if (chol_rcond(w, k, w->Ac, &c->rcond_c) || c->rcond_c < c->rank_tol)
        return tlbf_error_set(
            err, TLBF_ERANK,
            "tlbf_control_compute: the constrained task Jacobian J Theta (%d x %d) is "
            "rank-deficient (rcond of J M^-1 Theta^T J^T = %.3g): the task asks "
            "for motion the constraints forbid, its rows are redundant on the "
            "constraint manifold, or the configuration is singular for it (e.g. "
            "a straight elbow for a hand task)",
            k, n, c->rcond_c);
    chol_inverse(k, w->Ac, c->Lambda_c);
    transpose(n, k, w->Y, w->T);
    LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', k, n, w->Ac, k, w->T, k); /* T = Jbar_c^T */
    transpose(k, n, w->T, c->Jbar_c);
    /* jdc = Jdot u - J Phibar Phidot u */
    memcpy(w->jdc, Jdot_u, (size_t)k * sizeof(double));
    if (mc > 0)
        cblas_dgemv(CblasColMajor, CblasNoTrans, k, mc, -1.0, w->JPhibar, k, Phidot_u, 1, 1.0,
                    w->jdc, 1);
    /* mu_c = Jbar_c^T b - Lambda_c jdc ; p_c = Jbar_c^T g */
    cblas_dgemv(CblasColMajor, CblasNoTrans, k, n, 1.0, w->T, k, b, 1, 0.0, c->mu_c, 1);
    cblas_dsymv(CblasColMajor, CblasLower, k, -1.0, c->Lambda_c, k, w->jdc, 1, 1.0, c->mu_c, 1);
    cblas_dgemv(CblasColMajor, CblasNoTrans, k, n, 1.0, w->T, k, g, 1, 0.0, c->p_c, 1);
    /* N_c^T = Theta^T (I - J^T Jbar_c^T) = Theta^T - (J Theta)^T Jbar_c^T */
    transpose(n, n, c->Theta, c->NcT);
    cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, n, n, k, -1.0, c->Jc, k, w->T, k, 1.0,
                c->NcT, n);

    /* ---- unconstrained task space (MATH 3) */
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, k, k, n, 1.0, J, k, w->MiJT, n, 0.0,
                w->Au, k);
    symmetrize(k, w->Au);
    if (chol_rcond(w, k, w->Au, &c->rcond_u) || c->rcond_u < c->rank_tol)
        return tlbf_error_set(
            err, TLBF_ERANK,
            "tlbf_control_compute: the task Jacobian J (%d x %d) is rank-deficient "
            "(rcond of J M^-1 J^T = %.3g): redundant task rows or a singular "
            "configuration",
            k, n, c->rcond_u);
    chol_inverse(k, w->Au, c->Lambda);
    transpose(n, k, w->MiJT, w->T);
    LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', k, n, w->Au, k, w->T, k); /* T = Jbar^T */
    transpose(k, n, w->T, c->Jbar);
    cblas_dgemv(CblasColMajor, CblasNoTrans, k, n, 1.0, w->T, k, b, 1, 0.0, c->mu, 1);
    cblas_dsymv(CblasColMajor, CblasLower, k, -1.0, c->Lambda, k, Jdot_u, 1, 1.0, c->mu, 1);
    cblas_dgemv(CblasColMajor, CblasNoTrans, k, n, 1.0, w->T, k, g, 1, 0.0, c->p, 1);
    memset(c->NT, 0, N * N * sizeof(double));
    for (int i = 0; i < n; ++i)
        c->NT[IDX(i, i, n)] = 1.0;
    cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, n, n, k, -1.0, J, k, w->T, k, 1.0, c->NT,
                n);
    return TLBF_OK;
}

void tlbf_control_fstar(int k, const double *kp, const double *kv, const double *e,
                        const double *edot, const double *xddot_d, double *fstar)
{
    for (int i = 0; i < k; ++i)
        fstar[i] = kp[i] * e[i] + kv[i] * edot[i] + (xddot_d ? xddot_d[i] : 0.0);
}

int tlbf_control_law(tlbf_control *c, const double *fstar, const double *tau0,
                     const double *lambda_d, double *tau, double *lambda, tlbf_error *err)
{
    control_priv *w = c->priv;
    const int n = c->n, mc = c->mc, k = c->k, np = c->np;
    if (!fstar) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_control_law: NULL f*");
    if (!tlbf_all_finite(fstar, (size_t)k))
        return tlbf_error_set(err, TLBF_ENUMERIC,
                              "tlbf_control_law: non-finite commanded acceleration f*");

    /* Fc = Lambda_c f* + mu_c + p_c */
    for (int i = 0; i < k; ++i)
        c->Fc[i] = c->mu_c[i] + c->p_c[i];
    cblas_dsymv(CblasColMajor, CblasLower, k, 1.0, c->Lambda_c, k, fstar, 1, 1.0, c->Fc, 1);
    /* Gamma_par = Theta^T J^T Fc + N_c^T tau0 */
    cblas_dgemv(CblasColMajor, CblasTrans, k, n, 1.0, w->J, k, c->Fc, 1, 0.0, w->vn, 1);
    cblas_dgemv(CblasColMajor, CblasTrans, n, n, 1.0, c->Theta, n, w->vn, 1, 0.0, c->Gamma_par, 1);
    if (tau0) {
        memcpy(c->tau0_used, tau0, (size_t)n * sizeof(double));
        cblas_dgemv(CblasColMajor, CblasNoTrans, n, n, 1.0, c->NcT, n, tau0, 1, 1.0, c->Gamma_par,
                    1);
    } else {
        memset(c->tau0_used, 0, (size_t)n * sizeof(double));
    }

    /* nu_d: the multiplier offset that commands lambda_d (MATH 4.1), else 0 */
    for (int j = 0; j < mc; ++j)
        c->nu[j] = lambda_d ? c->alpha[j] + c->rho[j] - lambda_d[j] : 0.0;

    if (np > 0) {
        /* B = S_p Phi^T (np x mc): B(a, j) = Phi(j, p_a) */
        for (int j = 0; j < mc; ++j)
            for (int a = 0; a < np; ++a)
                w->B[IDX(a, j, np)] = w->Phi[IDX(j, w->pidx[a], mc)];
        /* r = -S_p Gamma_par - B nu_d */
        for (int a = 0; a < np; ++a)
            w->rhs[a] = -c->Gamma_par[w->pidx[a]];
        if (mc > 0)
            cblas_dgemv(CblasColMajor, CblasNoTrans, np, mc, -1.0, w->B, np, c->nu, 1, 1.0, w->rhs,
                        1);
        if (np == mc) {
            double anorm = 0, rc = 0;
            for (int j = 0; j < mc; ++j) {
                double s = 0;
                for (int a = 0; a < np; ++a)
                    s += fabs(w->B[IDX(a, j, np)]);
                if (s > anorm) anorm = s;
            }
            lapack_int info = LAPACKE_dgetrf_work(LAPACK_COL_MAJOR, np, np, w->B, np, w->ipiv);
            if (info == 0)
                info = LAPACKE_dgecon_work(LAPACK_COL_MAJOR, '1', np, w->B, np, anorm, &rc,
                                           w->con_work, w->con_iwork);
            if (info != 0 || !(rc >= c->rank_tol))
                return tlbf_error_set(
                    err, TLBF_ERANK,
                    "tlbf_control_law: S_p Phi^T (%d x %d) is singular (rcond %.3g): "
                    "the passive coordinates cannot be held unactuated by "
                    "constraint forces",
                    np, mc, rc);
            LAPACKE_dgetrs_work(LAPACK_COL_MAJOR, 'N', np, 1, w->B, np, w->ipiv, w->rhs, np);
            for (int j = 0; j < mc; ++j)
                c->nu[j] += w->rhs[j];
        } else if (np < mc) {
            /* minimum-norm correction: dnu = B^T (B B^T)^-1 r */
            cblas_dsyrk(CblasColMajor, CblasLower, CblasNoTrans, np, mc, 1.0, w->B, np, 0.0, w->BBt,
                        np);
            double rc = 0;
            if (chol_rcond(w, np, w->BBt, &rc) || rc < c->rank_tol)
                return tlbf_error_set(err, TLBF_ERANK,
                                      "tlbf_control_law: S_p Phi^T (%d x %d) has dependent rows "
                                      "(rcond %.3g)",
                                      np, mc, rc);
            LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', np, 1, w->BBt, np, w->rhs, np);
            cblas_dgemv(CblasColMajor, CblasTrans, np, mc, 1.0, w->B, np, w->rhs, 1, 1.0, c->nu, 1);
        } else {
            /* np > mc: unknowns (delta tau0, dnu), A = [S_p N_c^T, S_p Phi^T] */
            const int cols = n + mc;
            for (int j = 0; j < n; ++j)
                for (int a = 0; a < np; ++a)
                    w->A[IDX(a, j, np)] = c->NcT[IDX(w->pidx[a], j, n)];
            for (int j = 0; j < mc; ++j)
                for (int a = 0; a < np; ++a)
                    w->A[IDX(a, n + j, np)] = w->B[IDX(a, j, np)];
            for (int i = np; i < cols; ++i)
                w->rhs[i] = 0.0;
            lapack_int rank = 0;
            lapack_int info =
                LAPACKE_dgelsd_work(LAPACK_COL_MAJOR, np, cols, 1, w->A, np, w->rhs, imax(np, cols),
                                    w->sv, 1e-12, &rank, w->ls_work, w->ls_lwork, w->ls_iwork);
            if (info != 0)
                return tlbf_error_set(
                    err, TLBF_ENUMERIC,
                    "tlbf_control_law: the least-squares passive-joint solve failed "
                    "(LAPACK dgelsd info %d)",
                    (int)info);
            /* delta tau0 = rhs[0..n), dnu = rhs[n..n+mc) */
            for (int i = 0; i < n; ++i)
                c->tau0_used[i] += w->rhs[i];
            cblas_dgemv(CblasColMajor, CblasNoTrans, n, n, 1.0, c->NcT, n, w->rhs, 1, 1.0,
                        c->Gamma_par, 1);
            for (int j = 0; j < mc; ++j)
                c->nu[j] += w->rhs[n + j];
        }
    }

    /* tau = Gamma_par + Phi^T nu ; lambda = alpha + rho - nu */
    memcpy(c->tau, c->Gamma_par, (size_t)n * sizeof(double));
    if (mc > 0)
        cblas_dgemv(CblasColMajor, CblasTrans, mc, n, 1.0, w->Phi, mc, c->nu, 1, 1.0, c->tau, 1);
    for (int j = 0; j < mc; ++j)
        c->lambda[j] = c->alpha[j] + c->rho[j] - c->nu[j];
    double r2 = 0;
    for (int a = 0; a < np; ++a)
        r2 += c->tau[w->pidx[a]] * c->tau[w->pidx[a]];
    c->passive_residual = sqrt(r2);
    if (tau) memcpy(tau, c->tau, (size_t)n * sizeof(double));
    if (lambda && mc > 0) memcpy(lambda, c->lambda, (size_t)mc * sizeof(double));
    if (!tlbf_all_finite(c->tau, (size_t)n))
        return tlbf_error_set(err, TLBF_ENUMERIC, "tlbf_control_law: non-finite control torque");
    return TLBF_OK;
}
