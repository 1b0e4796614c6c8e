/* tlbf_function.c - the scalar functions of joint coordinates that OpenSim
 * models use (joint axes, coupler constraints, moving path points).
 *
 * Representation of the prepared splines: for the cubic splines the owned
 * `work` array holds, for each knot i, the coefficients of the cubic on
 * [x[i], x[i+1]]:
 *     s(x) = y[i] + b[i] dx + c[i] dx^2 + d[i] dx^3,   dx = x - x[i]
 * stored as b = work[0..n), c = work[n..2n), d = work[2n..3n). b[n-1] is the
 * slope at the last knot and c[n-1] half the second derivative there. The
 * piecewise linear function stores its segment slopes in work[0..n).
 *
 * Extrapolation (all knot-based types): linear, with the slope at the end
 * knot, exactly as OpenSim's SimmSpline, PiecewiseLinearFunction and the
 * historical NaturalCubicSpline do (their calcValue returns
 * y[0] + (x - x[0]) b[0] below the range; second derivative 0 outside).
 *
 * Natural cubic spline: coefficients from GSL's gsl_interp_cspline (second
 * derivative 0 at both ends). Note that OpenSim itself maps the XML type
 * "NaturalCubicSpline" to SimmSpline (RegisterTypes_osimCommon.cpp: "old
 * NaturalCubicSpline (which wasn't a natural cubic spline)"), so an .osim
 * reader that wants OpenSim's numbers should use TLBF_FN_SIMM_SPLINE for it.
 *
 * SimmSpline: written by hand because no packaged library offers it. It is
 * the Forsythe-Malcolm-Moler cubic spline ("Computer Methods for Mathematical
 * Computations", 1977, routine SPLINE): the end conditions match the third
 * derivative at each end to that of the cubic through the first (last) four
 * points, so a cubic is reproduced exactly; with three knots the end third
 * derivatives are 0, which gives the parabola through the three points; with
 * two knots it is the line. The algorithm follows OpenSim's SimmSpline
 * (calcCoefficients / calcValue), re-derived here, not copied. */
#include "tlbf_base.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_interp.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* -------------------------------------------------------------- helpers */

static int uses_knots(tlbf_function_type t)
{
    return t == TLBF_FN_NATURAL_CUBIC_SPLINE || t == TLBF_FN_SIMM_SPLINE ||
        t == TLBF_FN_PIECEWISE_LINEAR;
}

static int uses_coefficients(tlbf_function_type t)
{
    return t == TLBF_FN_CONSTANT || t == TLBF_FN_LINEAR || t == TLBF_FN_POLYNOMIAL;
}

/* Number of doubles of `work` for a prepared function of this type and size. */
static size_t work_size(const tlbf_function *f)
{
    switch (f->type) {
    case TLBF_FN_NATURAL_CUBIC_SPLINE:
    case TLBF_FN_SIMM_SPLINE: return 3 * (size_t)f->n;
    case TLBF_FN_PIECEWISE_LINEAR: return (size_t)f->n;
    default: return 0;
    }
}

static const char *type_name(tlbf_function_type t)
{
    switch (t) {
    case TLBF_FN_CONSTANT: return "constant";
    case TLBF_FN_LINEAR: return "linear";
    case TLBF_FN_NATURAL_CUBIC_SPLINE: return "natural_cubic_spline";
    case TLBF_FN_SIMM_SPLINE: return "simm_spline";
    case TLBF_FN_PIECEWISE_LINEAR: return "piecewise_linear";
    case TLBF_FN_POLYNOMIAL: return "polynomial";
    }
    return "unknown";
}

static double *dup_array(const double *src, int n)
{
    if (!src || n <= 0) return NULL;
    double *p = malloc((size_t)n * sizeof *p);
    if (p) memcpy(p, src, (size_t)n * sizeof *p);
    return p;
}

/* Index k of the segment [x[k], x[k+1]] holding t, x[0] <= t <= x[n-1], n >= 2. */
static int find_segment(const double *x, int n, double t)
{
    int lo = 0, hi = n - 1; /* invariant: x[lo] <= t, and t <= x[hi] */
    while (hi - lo > 1) {
        int mid = lo + (hi - lo) / 2;
        if (t < x[mid])
            hi = mid;
        else
            lo = mid;
    }
    return lo;
}

/* --------------------------------------------------------- preparation */

/* FMM cubic spline coefficients (OpenSim SimmSpline), n >= 3, x strictly
 * increasing. Solves the tridiagonal system for sigma_i = s''(x_i)/6
 * (Forsythe, Malcolm & Moler's formulation; "c" below before scaling) with
 * end rows  -h0 s0 + h0 s1 = h0^2 * f[x0..x3]  (and the mirror at the end),
 * i.e. the third derivative at each end equals that of the interpolating
 * cubic through the four end points. b: diagonal, d: off-diagonal, c: rhs. */
static void simm_coefficients(int n, const double *x, const double *y, double *b, double *c,
                              double *d)
{
    const int nm1 = n - 1, nm2 = n - 2;
    d[0] = x[1] - x[0];
    c[1] = (y[1] - y[0]) / d[0];
    for (int i = 1; i < nm1; ++i) {
        d[i] = x[i + 1] - x[i];
        b[i] = 2.0 * (d[i - 1] + d[i]);
        c[i + 1] = (y[i + 1] - y[i]) / d[i];
        c[i] = c[i + 1] - c[i];
    }
    /* end conditions: third derivatives from divided differences */
    b[0] = -d[0];
    b[nm1] = -d[nm2];
    c[0] = 0.0;
    c[nm1] = 0.0;
    if (n > 3) {
        /* second divided differences over 3 points are c[i]/(x[i+1]-x[i-1]) */
        const double dd3_lo = c[2] / (x[3] - x[1]) - c[1] / (x[2] - x[0]);
        const double dd3_hi = c[nm2] / (x[nm1] - x[n - 3]) - c[n - 3] / (x[nm2] - x[n - 4]);
        c[0] = dd3_lo * d[0] * d[0] / (x[3] - x[0]);
        c[nm1] = -dd3_hi * d[nm2] * d[nm2] / (x[nm1] - x[n - 4]);
    }
    /* forward elimination (symmetric tridiagonal, off-diagonal d) */
    for (int i = 1; i < n; ++i) {
        const double t = d[i - 1] / b[i - 1];
        b[i] -= t * d[i - 1];
        c[i] -= t * c[i - 1];
    }
    /* back substitution: c[i] = sigma_i */
    c[nm1] /= b[nm1];
    for (int i = nm2; i >= 0; --i)
        c[i] = (c[i] - d[i] * c[i + 1]) / b[i];
    /* polynomial coefficients of each segment */
    b[nm1] = (y[nm1] - y[nm2]) / d[nm2] + d[nm2] * (c[nm2] + 2.0 * c[nm1]);
    for (int i = 0; i < nm1; ++i) {
        b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i]);
        d[i] = (c[i + 1] - c[i]) / d[i];
        c[i] *= 3.0;
    }
    c[nm1] *= 3.0;
    d[nm1] = d[nm2];
}

/* Natural cubic spline coefficients through GSL (n >= 3). GSL's cspline state
 * is opaque, so the per-knot slope and curvature are read back with
 * gsl_interp_eval_deriv/_deriv2 at the knots (exact: the spline is C2) and the
 * cubic term follows from the curvature jump. */
static int natural_coefficients(int n, const double *x, const double *y, double *b, double *c,
                                double *d, tlbf_error *err)
{
    gsl_interp *interp = gsl_interp_alloc(gsl_interp_cspline, (size_t)n);
    if (!interp) return tlbf_error_set(err, TLBF_ENOMEM, "natural cubic spline: out of memory");
    int st = gsl_interp_init(interp, x, y, (size_t)n);
    for (int i = 0; st == GSL_SUCCESS && i < n; ++i) {
        double d1 = 0.0, d2 = 0.0;
        st = gsl_interp_eval_deriv_e(interp, x, y, x[i], NULL, &d1);
        if (st == GSL_SUCCESS) st = gsl_interp_eval_deriv2_e(interp, x, y, x[i], NULL, &d2);
        b[i] = d1;
        c[i] = 0.5 * d2;
    }
    gsl_interp_free(interp);
    if (st != GSL_SUCCESS)
        return tlbf_error_set(err, TLBF_ENUMERIC, "natural cubic spline: GSL failed (%s)",
                              gsl_strerror(st));
    /* the natural end conditions hold exactly; GSL leaves rounding residue */
    c[0] = 0.0;
    c[n - 1] = 0.0;
    for (int i = 0; i < n - 1; ++i)
        d[i] = (c[i + 1] - c[i]) / (3.0 * (x[i + 1] - x[i]));
    d[n - 1] = 0.0;
    return TLBF_OK;
}

int tlbf_function_prepare(tlbf_function *f, tlbf_error *err)
{
    if (!f) return tlbf_error_set(err, TLBF_EINVAL, "function: NULL");
    const int t = (int)f->type;
    if (t < TLBF_FN_CONSTANT || t > TLBF_FN_POLYNOMIAL)
        return tlbf_error_set(err, TLBF_EINVAL, "function: unknown type %d", t);
    const char *tn = type_name(f->type);
    if (f->n <= 0)
        return tlbf_error_set(err, TLBF_EINVAL, "%s function: needs at least one %s (n = %d)", tn,
                              uses_knots(f->type) ? "knot" : "coefficient", f->n);
    if (f->n_args < 0 || f->n_args > 6)
        return tlbf_error_set(err, TLBF_EINVAL, "%s function: %d arguments (0..6 allowed)", tn,
                              f->n_args);
    if (!isfinite(f->scale))
        return tlbf_error_set(err, TLBF_ENUMERIC, "%s function: scale %g is not finite", tn,
                              f->scale);
    switch (f->type) {
    case TLBF_FN_CONSTANT: break;
    case TLBF_FN_LINEAR:
        if (f->n != f->n_args + 1)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "linear function: %d coefficients for %d arguments "
                                  "(needs %d: one slope per argument, then the intercept)",
                                  f->n, f->n_args, f->n_args + 1);
        break;
    default:
        if (f->n_args != 1)
            return tlbf_error_set(err, TLBF_EINVAL, "%s function: takes exactly 1 argument, not %d",
                                  tn, f->n_args);
        break;
    }
    if (uses_coefficients(f->type)) {
        if (!f->c) return tlbf_error_set(err, TLBF_EINVAL, "%s function: no coefficients", tn);
        for (int i = 0; i < f->n; ++i)
            if (!isfinite(f->c[i]))
                return tlbf_error_set(err, TLBF_ENUMERIC,
                                      "%s function: coefficient %d is %g (not finite)", tn, i,
                                      f->c[i]);
    } else {
        if (!f->x || !f->y) return tlbf_error_set(err, TLBF_EINVAL, "%s function: no knots", tn);
        for (int i = 0; i < f->n; ++i) {
            if (!isfinite(f->x[i]))
                return tlbf_error_set(err, TLBF_ENUMERIC, "%s function: x[%d] is %g (not finite)",
                                      tn, i, f->x[i]);
            if (!isfinite(f->y[i]))
                return tlbf_error_set(err, TLBF_ENUMERIC, "%s function: y[%d] is %g (not finite)",
                                      tn, i, f->y[i]);
            if (i > 0 && !(f->x[i] > f->x[i - 1]))
                return tlbf_error_set(err, TLBF_EINVAL,
                                      "%s function: knots must be strictly increasing, "
                                      "but x[%d] = %.17g <= x[%d] = %.17g",
                                      tn, i, f->x[i], i - 1, f->x[i - 1]);
        }
    }

    free(f->work);
    f->work = NULL;
    const size_t nw = work_size(f);
    if (nw == 0) return TLBF_OK;
    double *w = calloc(nw, sizeof *w);
    if (!w) return tlbf_error_set(err, TLBF_ENOMEM, "%s function: out of memory", tn);
    const int n = f->n;
    int rc = TLBF_OK;
    if (f->type == TLBF_FN_PIECEWISE_LINEAR) {
        for (int i = 0; i + 1 < n; ++i)
            w[i] = (f->y[i + 1] - f->y[i]) / (f->x[i + 1] - f->x[i]);
        w[n - 1] = n > 1 ? w[n - 2] : 0.0;
    } else {
        double *b = w, *c = w + n, *d = w + 2 * n;
        if (n == 2) {
            b[0] = b[1] = (f->y[1] - f->y[0]) / (f->x[1] - f->x[0]);
        } else if (n >= 3) {
            if (f->type == TLBF_FN_SIMM_SPLINE)
                simm_coefficients(n, f->x, f->y, b, c, d);
            else
                rc = natural_coefficients(n, f->x, f->y, b, c, d, err);
        }
        /* n == 1: all zero, the constant y[0] */
    }
    if (rc == TLBF_OK && !tlbf_all_finite(w, nw))
        rc = tlbf_error_set(err, TLBF_ENUMERIC,
                            "%s function: spline coefficients are not finite "
                            "(knots too close together?)",
                            tn);
    if (rc != TLBF_OK) {
        free(w);
        return rc;
    }
    f->work = w;
    return TLBF_OK;
}

/* ---------------------------------------------------------- evaluation */

/* Value (order 0) or derivative (1..3) of a prepared knot function at t. */
static double eval_knots(const tlbf_function *f, double t, int order)
{
    const int n = f->n;
    const double *x = f->x, *y = f->y;
    if (!f->work) return NAN;
    if (n == 1) return order == 0 ? y[0] : 0.0;
    const double *b = f->work;
    if (f->type == TLBF_FN_PIECEWISE_LINEAR) {
        int k;
        if (t < x[0])
            k = 0;
        else if (t >= x[n - 1])
            k = n - 1;
        else
            k = find_segment(x, n, t);
        if (order == 0) {
            if (k == n - 1) return y[n - 1] + (t - x[n - 1]) * b[n - 1];
            return y[k] + (t - x[k]) * b[k];
        }
        return order == 1 ? b[k] : 0.0;
    }
    const double *c = f->work + n, *d = f->work + 2 * n;
    /* linear extrapolation with the end slopes, as OpenSim */
    if (t < x[0]) {
        if (order == 0) return y[0] + (t - x[0]) * b[0];
        return order == 1 ? b[0] : 0.0;
    }
    if (t > x[n - 1]) {
        if (order == 0) return y[n - 1] + (t - x[n - 1]) * b[n - 1];
        return order == 1 ? b[n - 1] : 0.0;
    }
    if (t == x[n - 1]) {
        /* the end knot: its own coefficients (exact y, slope, curvature) */
        switch (order) {
        case 0: return y[n - 1];
        case 1: return b[n - 1];
        case 2: return 2.0 * c[n - 1];
        default: return 6.0 * d[n - 2];
        }
    }
    const int k = find_segment(x, n, t);
    const double dx = t - x[k];
    switch (order) {
    case 0: return y[k] + dx * (b[k] + dx * (c[k] + dx * d[k]));
    case 1: return b[k] + dx * (2.0 * c[k] + 3.0 * dx * d[k]);
    case 2: return 2.0 * c[k] + 6.0 * dx * d[k];
    default: return 6.0 * d[k];
    }
}

/* d^order/dt^order of sum_k c[k] t^k (Horner on the differentiated series). */
static double eval_polynomial(const double *c, int n, double t, int order)
{
    double s = 0.0;
    for (int k = n - 1; k >= order; --k) {
        double falling = 1.0; /* k (k-1) ... (k-order+1) */
        for (int j = 0; j < order; ++j)
            falling *= (double)(k - j);
        s = s * t + falling * c[k];
    }
    return s;
}

double tlbf_function_value(const tlbf_function *f, const double *x)
{
    if (!f) return NAN;
    double v;
    switch (f->type) {
    case TLBF_FN_CONSTANT: v = f->c ? f->c[0] : NAN; break;
    case TLBF_FN_LINEAR:
        if (!f->c || (f->n_args > 0 && !x)) return NAN;
        v = f->c[f->n_args];
        for (int k = 0; k < f->n_args; ++k)
            v += f->c[k] * x[k];
        break;
    case TLBF_FN_POLYNOMIAL:
        if (!f->c || !x) return NAN;
        v = eval_polynomial(f->c, f->n, x[0], 0);
        break;
    case TLBF_FN_NATURAL_CUBIC_SPLINE:
    case TLBF_FN_SIMM_SPLINE:
    case TLBF_FN_PIECEWISE_LINEAR:
        if (!x || !f->x) return NAN;
        v = eval_knots(f, x[0], 0);
        break;
    default: return NAN;
    }
    return f->scale * v;
}

double tlbf_function_derivative(const tlbf_function *f, const double *x, int order,
                                const int *components)
{
    if (!f || order < 1 || order > 3 || !components) return NAN;
    for (int j = 0; j < order; ++j)
        if (components[j] < 0 || (f->type != TLBF_FN_CONSTANT && components[j] >= f->n_args))
            return NAN;
    double v;
    switch (f->type) {
    case TLBF_FN_CONSTANT: v = 0.0; break;
    case TLBF_FN_LINEAR:
        if (!f->c) return NAN;
        v = order == 1 ? f->c[components[0]] : 0.0;
        break;
    case TLBF_FN_POLYNOMIAL:
        if (!f->c || !x) return NAN;
        v = eval_polynomial(f->c, f->n, x[0], order);
        break;
    case TLBF_FN_NATURAL_CUBIC_SPLINE:
    case TLBF_FN_SIMM_SPLINE:
    case TLBF_FN_PIECEWISE_LINEAR:
        if (!x || !f->x) return NAN;
        v = eval_knots(f, x[0], order);
        break;
    default: return NAN;
    }
    return f->scale * v;
}

/* ---------------------------------------------------------- lifecycle */

void tlbf_function_free(tlbf_function *f)
{
    if (!f) return;
    free(f->x);
    free(f->y);
    free(f->c);
    free(f->work);
    memset(f, 0, sizeof *f);
}

int tlbf_function_copy(tlbf_function *dst, const tlbf_function *src, tlbf_error *err)
{
    if (!dst || !src) return tlbf_error_set(err, TLBF_EINVAL, "function copy: NULL argument");
    tlbf_function f = *src;
    f.x = f.y = f.c = f.work = NULL;
    int ok = 1;
    if (src->x) ok &= (f.x = dup_array(src->x, src->n)) != NULL || src->n <= 0;
    if (src->y) ok &= (f.y = dup_array(src->y, src->n)) != NULL || src->n <= 0;
    if (src->c) ok &= (f.c = dup_array(src->c, src->n)) != NULL || src->n <= 0;
    if (src->work) {
        const size_t nw = work_size(src);
        if (nw > 0) {
            f.work = malloc(nw * sizeof *f.work);
            if (f.work)
                memcpy(f.work, src->work, nw * sizeof *f.work);
            else
                ok = 0;
        }
    }
    if (!ok) {
        tlbf_function_free(&f);
        return tlbf_error_set(err, TLBF_ENOMEM, "function copy: out of memory");
    }
    *dst = f;
    return TLBF_OK;
}

static int same_doubles(const double *a, const double *b, int n)
{
    if (n <= 0) return 1;
    if (!a || !b) return a == b;
    return memcmp(a, b, (size_t)n * sizeof *a) == 0;
}

int tlbf_function_equal(const tlbf_function *a, const tlbf_function *b)
{
    if (a == b) return 1;
    if (!a || !b) return 0;
    if (a->type != b->type || a->n_args != b->n_args || a->n != b->n) return 0;
    if (memcmp(&a->scale, &b->scale, sizeof a->scale) != 0) return 0;
    if (uses_knots(a->type))
        return same_doubles(a->x, b->x, a->n) && same_doubles(a->y, b->y, a->n);
    if (uses_coefficients(a->type)) return same_doubles(a->c, b->c, a->n);
    return 1;
}

/* -------------------------------------------------------- constructors */

int tlbf_function_make_constant(tlbf_function *dst, double value, tlbf_error *err)
{
    if (!dst) return tlbf_error_set(err, TLBF_EINVAL, "constant function: NULL destination");
    memset(dst, 0, sizeof *dst);
    dst->type = TLBF_FN_CONSTANT;
    dst->n_args = 0;
    dst->n = 1;
    dst->scale = 1.0;
    dst->c = malloc(sizeof *dst->c);
    if (!dst->c) return tlbf_error_set(err, TLBF_ENOMEM, "constant function: out of memory");
    dst->c[0] = value;
    int rc = tlbf_function_prepare(dst, err);
    if (rc != TLBF_OK) tlbf_function_free(dst);
    return rc;
}

int tlbf_function_make_linear(tlbf_function *dst, int n_args, const double *slopes,
                              double intercept, tlbf_error *err)
{
    if (!dst) return tlbf_error_set(err, TLBF_EINVAL, "linear function: NULL destination");
    memset(dst, 0, sizeof *dst);
    if (n_args < 0 || n_args > 6 || (n_args > 0 && !slopes))
        return tlbf_error_set(err, TLBF_EINVAL, "linear function: bad arguments (n_args %d)",
                              n_args);
    dst->type = TLBF_FN_LINEAR;
    dst->n_args = n_args;
    dst->n = n_args + 1;
    dst->scale = 1.0;
    dst->c = malloc((size_t)dst->n * sizeof *dst->c);
    if (!dst->c) return tlbf_error_set(err, TLBF_ENOMEM, "linear function: out of memory");
    for (int k = 0; k < n_args; ++k)
        dst->c[k] = slopes[k];
    dst->c[n_args] = intercept;
    int rc = tlbf_function_prepare(dst, err);
    if (rc != TLBF_OK) tlbf_function_free(dst);
    return rc;
}
