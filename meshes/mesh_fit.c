/* mesh_fit.c - robust geometric least-squares fits of wrap surfaces
 * (sphere, cylinder, ellipsoid, torus) to points of a bone mesh
 * (docs/meshes.md, "Fitting"). GSL's gsl_multifit_nlinear minimizes the
 * weighted orthogonal distances; the distances, their Jacobian and the
 * Cauchy reweighting around the solver are written here, since no packaged
 * library offers geometric fits of these shapes. */
#include "mesh_internal.h"

#include <gsl/gsl_blas.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_multifit.h>
#include <gsl/gsl_multifit_nlinear.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MAX_PARAMS 9
#define CAUCHY_C 2.385 /* 95% efficiency at the normal distribution */
#define MAX_ROUNDS 40

static const char *shape_name(tlbf_wrap_type s)
{
    switch (s) {
    case TLBF_WRAP_SPHERE: return "sphere";
    case TLBF_WRAP_CYLINDER: return "cylinder";
    case TLBF_WRAP_ELLIPSOID: return "ellipsoid";
    case TLBF_WRAP_TORUS: return "torus";
    }
    return "?";
}

static int n_params(tlbf_wrap_type s)
{
    switch (s) {
    case TLBF_WRAP_SPHERE: return 4;    /* centre, radius */
    case TLBF_WRAP_CYLINDER: return 5;  /* axis tilt 2, centre in the plane 2, radius */
    case TLBF_WRAP_ELLIPSOID: return 9; /* rotation 3, centre 3, radii 3 */
    case TLBF_WRAP_TORUS: return 7;     /* axis tilt 2, centre 3, ring and tube radii */
    }
    return 0;
}

int tlbf_mesh_fit_min_points(tlbf_wrap_type shape)
{
    return 2 * n_params(shape);
}

/* ------------------------------------------------------- small algebra */

static void matvec(const double R[9], const double x[3], double y[3])
{
    for (int i = 0; i < 3; ++i)
        y[i] = R[i] * x[0] + R[i + 3] * x[1] + R[i + 6] * x[2];
}

/* y = R^T x */
static void matTvec(const double R[9], const double x[3], double y[3])
{
    for (int i = 0; i < 3; ++i)
        y[i] = R[3 * i] * x[0] + R[3 * i + 1] * x[1] + R[3 * i + 2] * x[2];
}

/* exp([w]x) by Rodrigues' formula. */
static void rotation_exp(const double w[3], double R[9])
{
    const double th = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    const double a = th > 1e-12 ? sin(th) / th : 1.0 - th * th / 6.0;
    const double b = th > 1e-6 ? (1.0 - cos(th)) / (th * th) : 0.5 - th * th / 24.0;
    const double K[9] = {0, w[2], -w[1], -w[2], 0, w[0], w[1], -w[0], 0};
    double K2[9];
    tlbf_mat3_mul(K, K, K2);
    for (int k = 0; k < 9; ++k)
        R[k] = (k % 4 == 0 ? 1.0 : 0.0) + a * K[k] + b * K2[k];
}

/* OpenSim body-fixed X-Y-Z angles of R = Rx(a) Ry(b) Rz(c). */
static void xyz_from_rotation(const double R[9], double q[3])
{
    const double r02 = R[6], r12 = R[7], r22 = R[8], r01 = R[3], r00 = R[0];
    q[1] = asin(fmax(-1.0, fmin(1.0, r02)));
    if (fabs(r02) < 1.0 - 1e-12) {
        q[0] = atan2(-r12, r22);
        q[2] = atan2(-r01, r00);
    } else { /* gimbal lock: put the whole turn in the first angle */
        q[0] = atan2(R[5], R[4]);
        q[2] = 0.0;
    }
    for (int i = 0; i < 3; ++i)
        q[i] += 0.0; /* no "-0" in the written model */
}

/* ---------------------------------------------------------- distances */

/* Orthogonal distance of q (ellipsoid frame) to the ellipsoid of semi-axes
 * e: the closest point x_i = e_i^2 q_i / (t + e_i^2) with the root t of
 * F(t) = sum (e_i q_i / (t + e_i^2))^2 - 1 (Eberly, "Distance from a point
 * to an ellipse, an ellipsoid, or a hyperellipsoid"). F is convex and
 * decreasing, and F >= 0 at t0 = max_i (e_i |q_i| - e_i^2) and at
 * |e q| - max e^2, so Newton's steps from the larger rise monotonically to
 * the root. */
static double ellipsoid_distance(const double q[3], const double e_in[3], double closest[3])
{
    double e[3], y[3], scale = 0;
    for (int i = 0; i < 3; ++i) {
        e[i] = fabs(e_in[i]) + 1e-300;
        scale = fmax(scale, e[i]);
    }
    double t = -INFINITY, ey2 = 0;
    for (int i = 0; i < 3; ++i) {
        /* a point on a symmetry plane: nudged off it, so the root is
         * bracketed; the distance changes by far less than the tolerance */
        y[i] = fmax(fabs(q[i]), 1e-9 * scale);
        t = fmax(t, e[i] * y[i] - e[i] * e[i]);
        ey2 += e[i] * e[i] * y[i] * y[i];
    }
    /* F(t) >= |e y|^2 / (t + emax^2)^2 - 1 too: a start close to the root
     * for a point far outside */
    t = fmax(t, sqrt(ey2) - scale * scale);
    for (int it = 0; it < 100; ++it) {
        double f = -1.0, df = 0.0;
        for (int i = 0; i < 3; ++i) {
            const double den = t + e[i] * e[i], u = e[i] * y[i] / den;
            f += u * u;
            df -= 2.0 * u * u / den;
        }
        if (!(f > 0) || !(df < 0)) break;
        const double step = -f / df;
        t += step;
        if (step <= 1e-15 * (fabs(t) + scale * scale)) break;
    }
    double d2 = 0, s = 0;
    for (int i = 0; i < 3; ++i) {
        const double x = e[i] * e[i] * y[i] / (t + e[i] * e[i]);
        d2 += (y[i] - x) * (y[i] - x);
        s += (y[i] / e[i]) * (y[i] / e[i]);
        if (closest) closest[i] = q[i] < 0 ? -x : x; /* back to q's octant */
    }
    return s >= 1.0 ? sqrt(d2) : -sqrt(d2);
}

/* The current surface: a base pose (c0, R0) moved by the parameters. */
typedef struct surface {
    tlbf_wrap_type shape;
    double c[3], R[9];
    double a, b; /* sphere/cylinder radius a; torus ring a, tube b */
    double radii[3];
} surface;

static void surface_from_params(tlbf_wrap_type shape, const double c0[3], const double R0[9],
                                const double *x, surface *s)
{
    memset(s, 0, sizeof *s);
    s->shape = shape;
    double w[3] = {0, 0, 0}, dc[3] = {0, 0, 0}, Rd[9];
    switch (shape) {
    case TLBF_WRAP_SPHERE:
        memcpy(dc, x, 3 * sizeof *x);
        s->a = x[3];
        break;
    case TLBF_WRAP_CYLINDER:
        w[0] = x[0], w[1] = x[1];
        matvec(R0, (const double[3]){x[2], x[3], 0}, dc);
        s->a = x[4];
        break;
    case TLBF_WRAP_ELLIPSOID:
        memcpy(w, x, 3 * sizeof *x);
        memcpy(dc, x + 3, 3 * sizeof *x);
        memcpy(s->radii, x + 6, 3 * sizeof *x);
        break;
    case TLBF_WRAP_TORUS:
        w[0] = x[0], w[1] = x[1];
        memcpy(dc, x + 2, 3 * sizeof *x);
        s->a = x[5];
        s->b = x[6];
        break;
    }
    rotation_exp(w, Rd);
    tlbf_mat3_mul(R0, Rd, s->R);
    for (int i = 0; i < 3; ++i)
        s->c[i] = c0[i] + dc[i];
}

static double surface_distance(const surface *s, const double p[3])
{
    const double d[3] = {p[0] - s->c[0], p[1] - s->c[1], p[2] - s->c[2]};
    double q[3];
    switch (s->shape) {
    case TLBF_WRAP_SPHERE: return sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) - fabs(s->a);
    case TLBF_WRAP_CYLINDER: matTvec(s->R, d, q); return hypot(q[0], q[1]) - fabs(s->a);
    case TLBF_WRAP_ELLIPSOID: matTvec(s->R, d, q); return ellipsoid_distance(q, s->radii, NULL);
    case TLBF_WRAP_TORUS:
        matTvec(s->R, d, q);
        return hypot(hypot(q[0], q[1]) - fabs(s->a), q[2]) - fabs(s->b);
    }
    return NAN;
}

/* ------------------------------------------------------ the GSL problem */

typedef struct problem {
    const double *points;
    int n;
    tlbf_wrap_type shape;
    double c0[3], R0[9];
} problem;

static int residuals(const gsl_vector *x, void *data, gsl_vector *f)
{
    const problem *pb = data;
    surface s;
    surface_from_params(pb->shape, pb->c0, pb->R0, x->data, &s);
    for (int i = 0; i < pb->n; ++i)
        gsl_vector_set(f, (size_t)i, surface_distance(&s, pb->points + 3 * i));
    return GSL_SUCCESS;
}

/* The right Jacobian of the rotation exponential, Jr(w) (column-major):
 * R0 exp(w + dw) = R0 exp(w) exp([Jr dw]x) to first order. */
static void right_jacobian(const double w[3], double J[9])
{
    const double th2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2], th = sqrt(th2);
    const double a = th > 1e-4 ? (1 - cos(th)) / th2 : 0.5 - th2 / 24,
                 b = th > 1e-4 ? (th - sin(th)) / (th2 * th) : 1.0 / 6 - th2 / 120;
    const double K[9] = {0, w[2], -w[1], -w[2], 0, w[0], w[1], -w[0], 0};
    double K2[9];
    tlbf_mat3_mul(K, K, K2);
    for (int k = 0; k < 9; ++k)
        J[k] = (k % 4 == 0 ? 1.0 : 0.0) - a * K[k] + b * K2[k];
}

/* The distance's gradient with respect to q (the point in the surface's
 * frame) and to the sizes (sphere, cylinder: a; torus: a, b; ellipsoid:
 * the three semi-axes). */
static void distance_gradient(const surface *s, const double q[3], double gq[3], double gs[3])
{
    memset(gq, 0, 3 * sizeof *gq);
    memset(gs, 0, 3 * sizeof *gs);
    const double rho = hypot(q[0], q[1]);
    switch (s->shape) {
    case TLBF_WRAP_SPHERE: {
        const double r = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
        for (int i = 0; i < 3; ++i)
            gq[i] = r > 0 ? q[i] / r : (i == 2);
        gs[0] = s->a < 0 ? 1.0 : -1.0;
        break;
    }
    case TLBF_WRAP_CYLINDER:
        gq[0] = rho > 0 ? q[0] / rho : 1.0;
        gq[1] = rho > 0 ? q[1] / rho : 0.0;
        gq[2] = 0.0;
        gs[0] = s->a < 0 ? 1.0 : -1.0;
        break;
    case TLBF_WRAP_TORUS: {
        const double u = rho - fabs(s->a), t = hypot(u, q[2]);
        const double cu = t > 0 ? u / t : 1.0, cz = t > 0 ? q[2] / t : 0.0;
        gq[0] = cu * (rho > 0 ? q[0] / rho : 1.0);
        gq[1] = cu * (rho > 0 ? q[1] / rho : 0.0);
        gq[2] = cz;
        gs[0] = -cu * (s->a < 0 ? -1.0 : 1.0);
        gs[1] = s->b < 0 ? 1.0 : -1.0;
        break;
    }
    case TLBF_WRAP_ELLIPSOID: {
        /* the outward normal at the closest point x; moving a semi-axis
         * moves the surface by dF/de / |grad F| (F = sum x^2/e^2 - 1) */
        double x[3], n[3], nn = 0;
        ellipsoid_distance(q, s->radii, x);
        for (int i = 0; i < 3; ++i) {
            const double e = fabs(s->radii[i]) + 1e-300;
            n[i] = x[i] / (e * e);
            nn += n[i] * n[i];
        }
        nn = sqrt(nn);
        for (int i = 0; i < 3; ++i) {
            const double e = fabs(s->radii[i]) + 1e-300;
            gq[i] = nn > 0 ? n[i] / nn : 0.0;
            gs[i] =
                nn > 0 ? -(x[i] * x[i] / (e * e * e)) / nn * (s->radii[i] < 0 ? -1.0 : 1.0) : 0.0;
        }
        break;
    }
    }
}

/* The Jacobian of residuals(): per point, through q = R^T (p - c). */
static int jacobian(const gsl_vector *xv, void *data, gsl_matrix *J)
{
    const problem *pb = data;
    const double *x = xv->data;
    surface s;
    surface_from_params(pb->shape, pb->c0, pb->R0, x, &s);
    double w[3] = {0, 0, 0}, Jr[9];
    if (pb->shape == TLBF_WRAP_ELLIPSOID) memcpy(w, x, sizeof w);
    if (pb->shape == TLBF_WRAP_CYLINDER || pb->shape == TLBF_WRAP_TORUS) w[0] = x[0], w[1] = x[1];
    right_jacobian(w, Jr);
    for (int i = 0; i < pb->n; ++i) {
        const double *p = pb->points + 3 * i;
        const double d[3] = {p[0] - s.c[0], p[1] - s.c[1], p[2] - s.c[2]};
        double q[3], gq[3], gs[3], gc[3], gw[3], gr[3];
        matTvec(s.R, d, q);
        distance_gradient(&s, q, gq, gs);
        matvec(s.R, gq, gc); /* d(dist)/dc = -R gq */
        /* d(dist)/dw = Jr^T (gq x q) */
        const double cr[3] = {gq[1] * q[2] - gq[2] * q[1], gq[2] * q[0] - gq[0] * q[2],
                              gq[0] * q[1] - gq[1] * q[0]};
        matTvec(Jr, cr, gw);
        double *row = gsl_matrix_ptr(J, (size_t)i, 0);
        switch (pb->shape) {
        case TLBF_WRAP_SPHERE:
            for (int k = 0; k < 3; ++k)
                row[k] = -gc[k];
            row[3] = gs[0];
            break;
        case TLBF_WRAP_CYLINDER:
            /* the centre moves by R0 (u, v, 0) */
            matTvec(pb->R0, gc, gr);
            row[0] = gw[0], row[1] = gw[1], row[2] = -gr[0], row[3] = -gr[1], row[4] = gs[0];
            break;
        case TLBF_WRAP_ELLIPSOID:
            for (int k = 0; k < 3; ++k) {
                row[k] = gw[k];
                row[3 + k] = -gc[k];
                row[6 + k] = gs[k];
            }
            break;
        case TLBF_WRAP_TORUS:
            row[0] = gw[0], row[1] = gw[1];
            for (int k = 0; k < 3; ++k)
                row[2 + k] = -gc[k];
            row[5] = gs[0], row[6] = gs[1];
            break;
        }
    }
    return GSL_SUCCESS;
}

/* The parameters at the base pose (zero rotation and shift). */
static void base_params(const surface *s, double *x)
{
    memset(x, 0, MAX_PARAMS * sizeof *x);
    switch (s->shape) {
    case TLBF_WRAP_SPHERE: x[3] = s->a; break;
    case TLBF_WRAP_CYLINDER: x[4] = s->a; break;
    case TLBF_WRAP_ELLIPSOID: memcpy(x + 6, s->radii, 3 * sizeof *x); break;
    case TLBF_WRAP_TORUS:
        x[5] = s->a;
        x[6] = s->b;
        break;
    }
}

static double median_abs(const double *r, int n, double *work)
{
    for (int i = 0; i < n; ++i)
        work[i] = fabs(r[i]);
    /* partial selection would do; n is small enough that sorting is fine */
    for (int i = 1; i < n; ++i) {
        double v = work[i];
        int j = i - 1;
        while (j >= 0 && work[j] > v) {
            work[j + 1] = work[j];
            --j;
        }
        work[j + 1] = v;
    }
    return n % 2 ? work[n / 2] : 0.5 * (work[n / 2 - 1] + work[n / 2]);
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double robust_sigma(const double *r, int n, double *work, double floor)
{
    double m;
    if (n > 64) {
        for (int i = 0; i < n; ++i)
            work[i] = fabs(r[i]);
        qsort(work, (size_t)n, sizeof *work, cmp_double);
        m = n % 2 ? work[n / 2] : 0.5 * (work[n / 2 - 1] + work[n / 2]);
    } else
        m = median_abs(r, n, work);
    return fmax(1.4826 * m, floor);
}

/* One weighted nonlinear solve from surface *s; *s becomes the solution. */
static int solve_weighted(problem *pb, surface *s, const gsl_vector *weights, int *gsl_status)
{
    const int p = n_params(pb->shape);
    memcpy(pb->c0, s->c, sizeof pb->c0);
    memcpy(pb->R0, s->R, sizeof pb->R0);
    double x0[MAX_PARAMS];
    base_params(s, x0);
    gsl_vector_view xv = gsl_vector_view_array(x0, (size_t)p);
    gsl_multifit_nlinear_fdf fdf = {residuals, jacobian, NULL, (size_t)pb->n, (size_t)p, pb,
                                    0,         0,        0};
    gsl_multifit_nlinear_parameters par = gsl_multifit_nlinear_default_parameters();
    par.fdtype = GSL_MULTIFIT_NLINEAR_CTRDIFF;
    gsl_multifit_nlinear_workspace *w =
        gsl_multifit_nlinear_alloc(gsl_multifit_nlinear_trust, &par, (size_t)pb->n, (size_t)p);
    if (!w) return TLBF_ENOMEM;
    int info = 0, rc = gsl_multifit_nlinear_winit(&xv.vector, weights, &fdf, w);
    /* a few dozen steps a round: the next round carries the solution on */
    if (rc == GSL_SUCCESS)
        rc = gsl_multifit_nlinear_driver(50, 1e-13, 1e-13, 0.0, NULL, NULL, &info, w);
    *gsl_status = rc;
    if (rc == GSL_SUCCESS || rc == GSL_EMAXITER || rc == GSL_ENOPROG) {
        const gsl_vector *x = gsl_multifit_nlinear_position(w);
        surface_from_params(pb->shape, pb->c0, pb->R0, x->data, s);
        rc = GSL_SUCCESS;
    }
    gsl_multifit_nlinear_free(w);
    return rc == GSL_SUCCESS ? TLBF_OK : TLBF_ENUMERIC;
}

/* Iteratively reweighted least squares with Cauchy weights from surface
 * *s. r[] receives the final distances. Returns the rounds used or < 0. */
static int irls(problem *pb, surface *s, double scale, double *r, double *work, double *sigma)
{
    gsl_vector *weights = gsl_vector_alloc((size_t)pb->n);
    if (!weights) return TLBF_ENOMEM;
    gsl_vector_set_all(weights, 1.0);
    int round = 0, status = 0;
    double prev_sigma = INFINITY;
    for (; round < MAX_ROUNDS; ++round) {
        surface before = *s;
        int rc = solve_weighted(pb, s, weights, &status);
        if (rc) {
            gsl_vector_free(weights);
            return rc;
        }
        for (int i = 0; i < pb->n; ++i)
            r[i] = surface_distance(s, pb->points + 3 * i);
        *sigma = robust_sigma(r, pb->n, work, 1e-12 * scale);
        for (int i = 0; i < pb->n; ++i) {
            const double u = r[i] / (CAUCHY_C * *sigma);
            gsl_vector_set(weights, (size_t)i, 1.0 / (1.0 + u * u));
        }
        double moved = 0;
        for (int i = 0; i < 3; ++i)
            moved = fmax(moved, fabs(s->c[i] - before.c[i]));
        moved = fmax(moved, fmax(fabs(s->a - before.a), fabs(s->b - before.b)));
        for (int i = 0; i < 3; ++i)
            moved = fmax(moved, fabs(s->radii[i] - before.radii[i]));
        for (int k = 0; k < 9; ++k)
            moved = fmax(moved, scale * fabs(s->R[k] - before.R[k]));
        /* the weights have settled when the robust scale has */
        if (round > 0 && (moved <= 1e-10 * scale || fabs(prev_sigma - *sigma) <= 1e-6 * *sigma))
            break;
        prev_sigma = *sigma;
    }
    gsl_vector_free(weights);
    return round + 1;
}

/* ------------------------------------------------------ initial guesses */

/* Centroid and the covariance's eigenvectors (columns of E, ascending
 * eigenvalues lam). */
static int principal_axes(const double *pts, int n, double c[3], double E[9], double lam[3])
{
    memset(c, 0, 3 * sizeof *c);
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k)
            c[k] += pts[3 * i + k] / n;
    double C[9] = {0};
    for (int i = 0; i < n; ++i)
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b)
                C[3 * a + b] += (pts[3 * i + a] - c[a]) * (pts[3 * i + b] - c[b]) / n;
    gsl_matrix_view Cv = gsl_matrix_view_array(C, 3, 3);
    gsl_vector *ev = gsl_vector_alloc(3);
    gsl_matrix *V = gsl_matrix_alloc(3, 3);
    gsl_eigen_symmv_workspace *w = gsl_eigen_symmv_alloc(3);
    int rc = (!ev || !V || !w) ? TLBF_ENOMEM : TLBF_OK;
    if (!rc && gsl_eigen_symmv(&Cv.matrix, ev, V, w)) rc = TLBF_ENUMERIC;
    if (!rc) {
        gsl_eigen_symmv_sort(ev, V, GSL_EIGEN_SORT_VAL_ASC);
        for (int j = 0; j < 3; ++j) {
            lam[j] = gsl_vector_get(ev, (size_t)j);
            for (int i = 0; i < 3; ++i)
                E[i + 3 * j] = gsl_matrix_get(V, (size_t)i, (size_t)j);
        }
        /* a proper rotation */
        const double det = E[0] * (E[4] * E[8] - E[7] * E[5]) - E[3] * (E[1] * E[8] - E[7] * E[2]) +
            E[6] * (E[1] * E[5] - E[4] * E[2]);
        if (det < 0)
            for (int i = 0; i < 3; ++i)
                E[i] = -E[i];
    }
    if (w) gsl_eigen_symmv_free(w);
    if (V) gsl_matrix_free(V);
    if (ev) gsl_vector_free(ev);
    return rc;
}

/* Algebraic sphere (or circle, dim 2, in the x-y plane of frame (c, R)):
 * |p|^2 = 2 c.p + k by linear least squares (Kasa). */
static int algebraic_sphere(const double *pts, int n, int dim, const double o[3], const double R[9],
                            double centre[3], double *radius)
{
    const size_t m = (size_t)dim + 1;
    gsl_matrix *A = gsl_matrix_alloc((size_t)n, m), *cov = gsl_matrix_alloc(m, m);
    gsl_vector *y = gsl_vector_alloc((size_t)n), *x = gsl_vector_alloc(m);
    gsl_multifit_linear_workspace *w = gsl_multifit_linear_alloc((size_t)n, m);
    int rc = (!A || !cov || !y || !x || !w) ? TLBF_ENOMEM : TLBF_OK;
    double chisq;
    if (!rc) {
        for (int i = 0; i < n; ++i) {
            const double d[3] = {pts[3 * i] - o[0], pts[3 * i + 1] - o[1], pts[3 * i + 2] - o[2]};
            double q[3], s2 = 0;
            matTvec(R, d, q);
            for (int k = 0; k < dim; ++k) {
                gsl_matrix_set(A, (size_t)i, (size_t)k, 2.0 * q[k]);
                s2 += q[k] * q[k];
            }
            gsl_matrix_set(A, (size_t)i, (size_t)dim, 1.0);
            gsl_vector_set(y, (size_t)i, s2);
        }
        if (gsl_multifit_linear(A, y, x, cov, &chisq, w)) rc = TLBF_ENUMERIC;
    }
    if (!rc) {
        double q[3] = {0, 0, 0}, s2 = 0;
        for (int k = 0; k < dim; ++k) {
            q[k] = gsl_vector_get(x, (size_t)k);
            s2 += q[k] * q[k];
        }
        const double r2 = gsl_vector_get(x, (size_t)dim) + s2;
        matvec(R, q, centre);
        for (int k = 0; k < 3; ++k)
            centre[k] += o[k];
        *radius = r2 > 0 ? sqrt(r2) : 0.0;
        if (!(r2 > 0) || !isfinite(r2)) rc = TLBF_ENUMERIC;
    }
    if (w) gsl_multifit_linear_free(w);
    if (A) gsl_matrix_free(A);
    if (cov) gsl_matrix_free(cov);
    if (y) gsl_vector_free(y);
    if (x) gsl_vector_free(x);
    return rc;
}

/* The starting surfaces for a shape (up to 3: one per principal axis for
 * the axial shapes, whose axis a region does not reveal by itself). */
static int initial_guesses(const double *pts, int n, tlbf_wrap_type shape, surface *g, int *ng)
{
    double c[3], E[9], lam[3];
    int rc = principal_axes(pts, n, c, E, lam);
    if (rc) return rc;
    *ng = 0;
    const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    if (shape == TLBF_WRAP_SPHERE || shape == TLBF_WRAP_ELLIPSOID) {
        surface s;
        memset(&s, 0, sizeof s);
        s.shape = shape;
        double r;
        if (algebraic_sphere(pts, n, 3, c, I, s.c, &r)) {
            memcpy(s.c, c, sizeof s.c);
            r = sqrt(3.0 * lam[2]);
        }
        s.a = r;
        memcpy(s.R, shape == TLBF_WRAP_SPHERE ? I : E, sizeof s.R);
        for (int k = 0; k < 3; ++k)
            s.radii[k] = r;
        g[(*ng)++] = s;
        return TLBF_OK;
    }
    for (int axis = 0; axis < 3; ++axis) {
        surface s;
        memset(&s, 0, sizeof s);
        s.shape = shape;
        /* the frame's z along this principal axis */
        const int ix = (axis + 1) % 3, iy = (axis + 2) % 3;
        for (int i = 0; i < 3; ++i) {
            s.R[i] = E[i + 3 * ix];
            s.R[i + 3] = E[i + 3 * iy];
            s.R[i + 6] = E[i + 3 * axis];
        }
        if (shape == TLBF_WRAP_CYLINDER) {
            double r;
            if (algebraic_sphere(pts, n, 2, c, s.R, s.c, &r)) continue;
            s.a = r;
        } else { /* torus: ring through the points' mean distance from the axis */
            memcpy(s.c, c, sizeof s.c);
            double rho = 0, tube = 0;
            for (int i = 0; i < n; ++i) {
                const double d[3] = {pts[3 * i] - c[0], pts[3 * i + 1] - c[1],
                                     pts[3 * i + 2] - c[2]};
                double q[3];
                matTvec(s.R, d, q);
                rho += hypot(q[0], q[1]) / n;
            }
            for (int i = 0; i < n; ++i) {
                const double d[3] = {pts[3 * i] - c[0], pts[3 * i + 1] - c[1],
                                     pts[3 * i + 2] - c[2]};
                double q[3];
                matTvec(s.R, d, q);
                tube += (pow(hypot(q[0], q[1]) - rho, 2) + q[2] * q[2]) / n;
            }
            s.a = rho;
            s.b = sqrt(tube);
        }
        g[(*ng)++] = s;
    }
    return *ng ? TLBF_OK : TLBF_ENUMERIC;
}

/* ------------------------------------------------------------ results */

/* Canonical form: positive sizes; a cylinder's centre at the middle of
 * its inliers along the axis, its length their extent. */
static void finish(const double *pts, int n, const double *r, double sigma, surface *s,
                   tlbf_mesh_fit *fit)
{
    s->a = fabs(s->a);
    s->b = fabs(s->b);
    for (int k = 0; k < 3; ++k)
        s->radii[k] = fabs(s->radii[k]);
    double zmin = INFINITY, zmax = -INFINITY, sum2 = 0, in2 = 0, maxd = 0;
    int inl = 0;
    for (int i = 0; i < n; ++i) {
        sum2 += r[i] * r[i];
        maxd = fmax(maxd, fabs(r[i]));
        if (fabs(r[i]) > 3.0 * sigma) continue;
        ++inl;
        in2 += r[i] * r[i];
        const double d[3] = {pts[3 * i] - s->c[0], pts[3 * i + 1] - s->c[1],
                             pts[3 * i + 2] - s->c[2]};
        double q[3];
        matTvec(s->R, d, q);
        zmin = fmin(zmin, q[2]);
        zmax = fmax(zmax, q[2]);
    }
    if (s->shape == TLBF_WRAP_CYLINDER && inl > 0) {
        double mid[3];
        matvec(s->R, (const double[3]){0, 0, 0.5 * (zmin + zmax)}, mid);
        for (int k = 0; k < 3; ++k)
            s->c[k] += mid[k];
        fit->length = zmax - zmin;
    }
    fit->shape = s->shape;
    memcpy(fit->center, s->c, sizeof fit->center);
    memcpy(fit->R, s->R, sizeof fit->R);
    xyz_from_rotation(s->R, fit->rotation_xyz);
    fit->radius = s->shape == TLBF_WRAP_TORUS ? s->b : s->a;
    fit->ring_radius = s->shape == TLBF_WRAP_TORUS ? s->a : 0.0;
    memcpy(fit->radii, s->radii, sizeof fit->radii);
    fit->n_points = n;
    fit->n_inliers = inl;
    fit->rms = sqrt(sum2 / n);
    fit->inlier_rms = inl ? sqrt(in2 / inl) : 0.0;
    fit->max_distance = maxd;
    fit->sigma = sigma;
}

double tlbf_mesh_fit_distance(const tlbf_mesh_fit *fit, const double p[3])
{
    surface s;
    memset(&s, 0, sizeof s);
    s.shape = fit->shape;
    memcpy(s.c, fit->center, sizeof s.c);
    memcpy(s.R, fit->R, sizeof s.R);
    s.a = fit->shape == TLBF_WRAP_TORUS ? fit->ring_radius : fit->radius;
    s.b = fit->radius;
    memcpy(s.radii, fit->radii, sizeof s.radii);
    return surface_distance(&s, p);
}

static int check_points(const double *points, int n, tlbf_wrap_type shape, double *scale,
                        tlbf_error *err)
{
    if (n_params(shape) == 0)
        return tlbf_error_set(err, TLBF_EINVAL, "fit: unknown shape %d", shape);
    const int need = tlbf_mesh_fit_min_points(shape);
    if (n < need)
        return tlbf_error_set(
            err, TLBF_EINVAL, "fit: the region holds %d point%s; %s %s fit needs at least %d", n,
            n == 1 ? "" : "s", shape == TLBF_WRAP_ELLIPSOID ? "an" : "a", shape_name(shape), need);
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) {
            const double x = points[3 * i + k];
            if (!isfinite(x))
                return tlbf_error_set(err, TLBF_ENUMERIC,
                                      "fit: point %d has a NaN or infinite coordinate", i);
            lo[k] = fmin(lo[k], x);
            hi[k] = fmax(hi[k], x);
        }
    *scale = sqrt(pow(hi[0] - lo[0], 2) + pow(hi[1] - lo[1], 2) + pow(hi[2] - lo[2], 2));
    if (!(*scale > 0) || !isfinite(*scale))
        return tlbf_error_set(err, TLBF_ENUMERIC,
                              "fit: the %d points are all the same point or too far apart", n);
    return TLBF_OK;
}

int tlbf_mesh_fit_shape(const double *points, int n, tlbf_wrap_type shape, tlbf_mesh_fit *fit,
                        tlbf_error *err)
{
    memset(fit, 0, sizeof *fit);
    double scale = 0.0;
    int rc = check_points(points, n, shape, &scale, err);
    if (rc) return rc;
    double *r = malloc(2 * (size_t)n * sizeof *r), *rbest = malloc((size_t)n * sizeof *r);
    if (!r || !rbest) {
        free(r);
        free(rbest);
        return tlbf_error_set(err, TLBF_ENOMEM, "fit: out of memory for %d points", n);
    }
    /* GSL's default handler aborts; a library must return errors instead */
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    surface g[3], best;
    int ng = 0, rounds = 0, found = 0;
    double best_sigma = INFINITY;
    rc = initial_guesses(points, n, shape, g, &ng);
    problem pb = {points, n, shape, {0, 0, 0}, {1, 0, 0, 0, 1, 0, 0, 0, 1}};
    for (int k = 0; rc == TLBF_OK && k < ng; ++k) {
        double sigma;
        const int used = irls(&pb, &g[k], scale, r, r + n, &sigma);
        if (used == TLBF_ENOMEM) rc = used;
        if (used < 0 || !(sigma < best_sigma)) continue;
        best = g[k];
        best_sigma = sigma;
        rounds = used;
        found = 1;
        memcpy(rbest, r, (size_t)n * sizeof *r);
    }
    gsl_set_error_handler(old);
    if (rc == TLBF_OK && !found) rc = TLBF_ENUMERIC;
    if (rc == TLBF_OK) {
        finish(points, n, rbest, best_sigma, &best, fit);
        fit->iterations = rounds;
        fit->settled = rounds <= MAX_ROUNDS;
        double size =
            fit->radius + fit->ring_radius + fit->radii[0] + fit->radii[1] + fit->radii[2];
        if (!isfinite(fit->rms) || !(size > 0) || size > 1e6 * scale)
            rc = tlbf_error_set(err, TLBF_ENUMERIC,
                                "fit: the %s fit degenerated (size %g for points spread over %g): "
                                "the region does not look like a %s",
                                shape_name(shape), size, scale, shape_name(shape));
    } else if (rc == TLBF_ENOMEM)
        tlbf_error_set(err, rc, "fit: out of memory");
    else
        tlbf_error_set(err, rc, "fit: the %s fit to %d points did not converge", shape_name(shape),
                       n);
    free(r);
    free(rbest);
    return rc;
}
