/* test_function.c - the scalar function evaluator (core/base/function.c).
 *
 * References: finite differences of the value (derivatives), the knots
 * themselves (interpolation), closed-form polynomials (FMM reproduces cubics;
 * the natural spline of collinear points is the line), the natural end
 * condition, and the published OpenSim extrapolation rule. */
#include "tlbf_test_util.h"
#include "tlbf_base.h"

#include <gsl/gsl_interp.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static void make_knots(tlbf_function *f, tlbf_function_type type, int n, const double *x,
                       const double *y)
{
    memset(f, 0, sizeof *f);
    f->type = type;
    f->n_args = 1;
    f->n = n;
    f->scale = 1.0;
    f->x = malloc((size_t)n * sizeof(double));
    f->y = malloc((size_t)n * sizeof(double));
    memcpy(f->x, x, (size_t)n * sizeof(double));
    memcpy(f->y, y, (size_t)n * sizeof(double));
}

static void make_coeffs(tlbf_function *f, tlbf_function_type type, int n_args, int n,
                        const double *c)
{
    memset(f, 0, sizeof *f);
    f->type = type;
    f->n_args = n_args;
    f->n = n;
    f->scale = 1.0;
    f->c = malloc((size_t)n * sizeof(double));
    memcpy(f->c, c, (size_t)n * sizeof(double));
}

static double val1(const tlbf_function *f, double t)
{
    return tlbf_function_value(f, &t);
}
static double der1(const tlbf_function *f, double t, int order)
{
    const int comp[3] = {0, 0, 0};
    return tlbf_function_derivative(f, &t, order, comp);
}

/* Central differences of order-(k-1) derivative vs the order-k derivative, at
 * points away from knots (where the third derivative jumps). */
static void check_fd(const tlbf_function *f, const double *pts, int npts, int max_order)
{
    const double h = 1e-6;
    for (int i = 0; i < npts; ++i) {
        const double t = pts[i];
        for (int k = 1; k <= max_order; ++k) {
            const double fp = k == 1 ? val1(f, t + h) : der1(f, t + h, k - 1);
            const double fm = k == 1 ? val1(f, t - h) : der1(f, t - h, k - 1);
            const double fd = (fp - fm) / (2 * h);
            const double an = der1(f, t, k);
            const double scale = fmax(1.0, fabs(an));
            if (fabs(fd - an) > 1e-6 * scale) {
                print_error("type %d, t = %g, order %d: analytic %.12g, FD %.12g\n", f->type, t, k,
                            an, fd);
                fail();
            }
        }
    }
}

static const double kx[] = {-1.0, -0.4, 0.1, 0.5, 1.2, 2.0, 2.3};
static const double ky[] = {0.3, -0.2, 0.8, 1.1, 0.4, -0.6, -0.1};
#define KN 7
/* points strictly inside segments, plus outside the range */
static const double kpts[] = {-1.7, -0.9, -0.2, 0.3, 0.9, 1.6, 2.2, 2.9};
#define KP 8

static void test_splines_interpolate_and_fd(void **state)
{
    (void)state;
    const tlbf_function_type types[] = {TLBF_FN_NATURAL_CUBIC_SPLINE, TLBF_FN_SIMM_SPLINE,
                                        TLBF_FN_PIECEWISE_LINEAR};
    for (int it = 0; it < 3; ++it) {
        tlbf_function f;
        tlbf_error err;
        make_knots(&f, types[it], KN, kx, ky);
        assert_int_equal(tlbf_function_prepare(&f, &err), 0);
        for (int i = 0; i < KN; ++i)
            assert_near(val1(&f, kx[i]), ky[i], 1e-14);
        check_fd(&f, kpts, KP, types[it] == TLBF_FN_PIECEWISE_LINEAR ? 1 : 3);
        /* continuity of value and (cubic) slope across interior knots */
        for (int i = 1; i < KN - 1; ++i) {
            assert_near(val1(&f, kx[i] - 1e-9), val1(&f, kx[i] + 1e-9), 1e-7);
            if (types[it] != TLBF_FN_PIECEWISE_LINEAR) {
                assert_near(der1(&f, kx[i] - 1e-9, 1), der1(&f, kx[i] + 1e-9, 1), 1e-6);
                assert_near(der1(&f, kx[i] - 1e-9, 2), der1(&f, kx[i] + 1e-9, 2), 1e-5);
            }
        }
        tlbf_function_free(&f);
    }
}

static void test_natural_end_condition_and_gsl(void **state)
{
    (void)state;
    tlbf_function f;
    tlbf_error err;
    make_knots(&f, TLBF_FN_NATURAL_CUBIC_SPLINE, KN, kx, ky);
    assert_int_equal(tlbf_function_prepare(&f, &err), 0);
    assert_near(der1(&f, kx[0], 2), 0.0, 1e-12);
    assert_near(der1(&f, kx[KN - 1], 2), 0.0, 1e-12);
    /* second derivative just inside the ends tends to 0 */
    assert_near(der1(&f, kx[0] + 1e-7, 2), 0.0, 1e-5);
    assert_near(der1(&f, kx[KN - 1] - 1e-7, 2), 0.0, 1e-5);
    /* the natural spline through points of a line is that line */
    double ly[KN];
    for (int i = 0; i < KN; ++i)
        ly[i] = 2.5 * kx[i] - 0.75;
    tlbf_function g;
    make_knots(&g, TLBF_FN_NATURAL_CUBIC_SPLINE, KN, kx, ly);
    assert_int_equal(tlbf_function_prepare(&g, &err), 0);
    for (int i = 0; i < KP; ++i) {
        assert_near(val1(&g, kpts[i]), (2.5 * kpts[i] - 0.75), 1e-12);
        assert_near(der1(&g, kpts[i], 1), 2.5, 1e-12);
    }
    tlbf_function_free(&g);
    tlbf_function_free(&f);
}

/* The natural spline's known closed form for 3 equally spaced knots
 * (0,0), (1,1), (2,0): M1 = s''(1) = -3, so s(0.5) = 0.6875. */
static void test_natural_closed_form(void **state)
{
    (void)state;
    const double x[3] = {0, 1, 2}, y[3] = {0, 1, 0};
    tlbf_function f;
    tlbf_error err;
    make_knots(&f, TLBF_FN_NATURAL_CUBIC_SPLINE, 3, x, y);
    assert_int_equal(tlbf_function_prepare(&f, &err), 0);
    /* s on [0,1]: s = a t + M1 t^3 / 6 with s(1) = 1 -> a = 1.5 */
    assert_near(val1(&f, 0.5), (1.5 * 0.5 - 0.5 * 0.125), 1e-14);
    assert_near(der1(&f, 1.0, 2), (-3.0), 1e-13);
    assert_near(der1(&f, 0.0, 1), 1.5, 1e-13);
    tlbf_function_free(&f);
}

static double cubic(double t)
{
    return 0.5 - 1.25 * t + 0.8 * t * t + 0.35 * t * t * t;
}
static double cubic_d1(double t)
{
    return -1.25 + 1.6 * t + 1.05 * t * t;
}
static double cubic_d2(double t)
{
    return 1.6 + 2.1 * t;
}

static void test_simm_reproduces_cubic(void **state)
{
    (void)state;
    double y[KN];
    for (int i = 0; i < KN; ++i)
        y[i] = cubic(kx[i]);
    tlbf_function f;
    tlbf_error err;
    make_knots(&f, TLBF_FN_SIMM_SPLINE, KN, kx, y);
    assert_int_equal(tlbf_function_prepare(&f, &err), 0);
    for (double t = kx[0]; t <= kx[KN - 1]; t += 0.0137) {
        assert_near(val1(&f, t), cubic(t), 1e-12);
        assert_near(der1(&f, t, 1), cubic_d1(t), 1e-11);
        assert_near(der1(&f, t, 2), cubic_d2(t), 1e-10);
        assert_near(der1(&f, t, 3), 2.1, 1e-9);
    }
    /* extrapolation is linear with the end slope (OpenSim SimmSpline) */
    const double lo = kx[0] - 0.5, hi = kx[KN - 1] + 0.7;
    assert_near(val1(&f, lo), (cubic(kx[0]) - 0.5 * cubic_d1(kx[0])), 1e-11);
    assert_near(val1(&f, hi), (cubic(kx[KN - 1]) + 0.7 * cubic_d1(kx[KN - 1])), 1e-11);
    assert_near(der1(&f, hi, 1), cubic_d1(kx[KN - 1]), 1e-11);
    assert_true(der1(&f, hi, 2) == 0.0 && der1(&f, lo, 3) == 0.0);
    /* the natural spline of the same data is NOT the cubic (its ends are straight) */
    tlbf_function g;
    make_knots(&g, TLBF_FN_NATURAL_CUBIC_SPLINE, KN, kx, y);
    assert_int_equal(tlbf_function_prepare(&g, &err), 0);
    assert_true(fabs(val1(&g, -0.7) - cubic(-0.7)) > 1e-4);
    tlbf_function_free(&g);

    /* three knots: the FMM end conditions give the parabola through them */
    const double px[3] = {0.0, 0.7, 2.0};
    double py[3];
    for (int i = 0; i < 3; ++i)
        py[i] = 1.0 - 2.0 * px[i] + 0.5 * px[i] * px[i];
    tlbf_function p;
    make_knots(&p, TLBF_FN_SIMM_SPLINE, 3, px, py);
    assert_int_equal(tlbf_function_prepare(&p, &err), 0);
    for (double t = 0.0; t <= 2.0; t += 0.05)
        assert_near(val1(&p, t), (1.0 - 2.0 * t + 0.5 * t * t), 1e-12);
    tlbf_function_free(&p);
    tlbf_function_free(&f);
}

static void test_few_knots(void **state)
{
    (void)state;
    const tlbf_function_type types[] = {TLBF_FN_NATURAL_CUBIC_SPLINE, TLBF_FN_SIMM_SPLINE,
                                        TLBF_FN_PIECEWISE_LINEAR};
    const double x2[2] = {0.2, 1.0}, y2[2] = {1.0, 3.0};
    for (int it = 0; it < 3; ++it) {
        tlbf_function f;
        tlbf_error err;
        make_knots(&f, types[it], 2, x2, y2);
        assert_int_equal(tlbf_function_prepare(&f, &err), 0);
        for (double t = -1.0; t < 2.0; t += 0.1) {
            assert_near(val1(&f, t), (1.0 + 2.5 * (t - 0.2)), 1e-13);
            assert_near(der1(&f, t, 1), 2.5, 1e-13);
            assert_true(der1(&f, t, 2) == 0.0);
        }
        tlbf_function_free(&f);
        make_knots(&f, types[it], 1, x2, y2);
        assert_int_equal(tlbf_function_prepare(&f, &err), 0);
        assert_true(val1(&f, -5.0) == 1.0 && val1(&f, 5.0) == 1.0);
        assert_true(der1(&f, 0.3, 1) == 0.0);
        tlbf_function_free(&f);
    }
}

static void test_piecewise_linear_extrapolation(void **state)
{
    (void)state;
    const double x[3] = {0, 1, 3}, y[3] = {0, 2, 3};
    tlbf_function f;
    tlbf_error err;
    make_knots(&f, TLBF_FN_PIECEWISE_LINEAR, 3, x, y);
    assert_int_equal(tlbf_function_prepare(&f, &err), 0);
    assert_near(val1(&f, 0.5), 1.0, 1e-15);
    assert_near(val1(&f, 2.0), 2.5, 1e-15);
    assert_near(val1(&f, -1.0), (-2.0), 1e-15); /* first segment's slope 2 */
    assert_near(val1(&f, 5.0), 4.0, 1e-15);     /* last segment's slope 0.5 */
    assert_true(der1(&f, 4.0, 1) == 0.5 && der1(&f, -4.0, 1) == 2.0);
    tlbf_function_free(&f);
}

static void test_polynomial_linear_constant(void **state)
{
    (void)state;
    tlbf_function p;
    tlbf_error err;
    const double c[4] = {0.5, -1.25, 0.8, 0.35}; /* ascending: the cubic() above */
    make_coeffs(&p, TLBF_FN_POLYNOMIAL, 1, 4, c);
    p.scale = -2.0;
    assert_int_equal(tlbf_function_prepare(&p, &err), 0);
    for (double t = -2.0; t <= 2.0; t += 0.25) {
        assert_near(val1(&p, t) + 2.0 * cubic(t), 0.0, 1e-13);
        assert_near(der1(&p, t, 1) + 2.0 * cubic_d1(t), 0.0, 1e-13);
        assert_near(der1(&p, t, 2) + 2.0 * cubic_d2(t), 0.0, 1e-13);
        assert_near(der1(&p, t, 3) + 2.0 * 2.1, 0.0, 1e-13);
    }
    const double pts[3] = {-1.3, 0.2, 1.9};
    check_fd(&p, pts, 3, 3);
    tlbf_function_free(&p);

    /* linear in 3 arguments: partials are the slopes, higher order 0 */
    tlbf_function l;
    const double slopes[3] = {1.5, -0.25, 2.0};
    assert_int_equal(tlbf_function_make_linear(&l, 3, slopes, 0.125, &err), 0);
    const double q[3] = {0.3, -1.2, 0.7};
    assert_near(tlbf_function_value(&l, q), (0.45 + 0.3 + 1.4 + 0.125), 1e-15);
    for (int j = 0; j < 3; ++j) {
        const int comp[3] = {j, 0, 1};
        /* finite difference in argument j */
        double qp[3], qm[3];
        memcpy(qp, q, sizeof qp);
        memcpy(qm, q, sizeof qm);
        qp[j] += 1e-6;
        qm[j] -= 1e-6;
        const double fd = (tlbf_function_value(&l, qp) - tlbf_function_value(&l, qm)) / 2e-6;
        assert_near(tlbf_function_derivative(&l, q, 1, comp), fd, 1e-8);
        assert_true(tlbf_function_derivative(&l, q, 1, comp) == slopes[j]);
        assert_true(tlbf_function_derivative(&l, q, 2, comp) == 0.0);
    }
    const int bad[1] = {3};
    assert_true(isnan(tlbf_function_derivative(&l, q, 1, bad)));
    assert_true(isnan(tlbf_function_derivative(&l, q, 4, bad)));

    tlbf_function k;
    assert_int_equal(tlbf_function_make_constant(&k, 0.42, &err), 0);
    k.scale = 3.0;
    assert_near(tlbf_function_value(&k, NULL), 1.26, 1e-15);
    const int c0[1] = {0};
    assert_true(tlbf_function_derivative(&k, q, 1, c0) == 0.0);

    /* copy and equality */
    tlbf_function l2, k2;
    assert_int_equal(tlbf_function_copy(&l2, &l, &err), 0);
    assert_int_equal(tlbf_function_copy(&k2, &k, &err), 0);
    assert_true(tlbf_function_equal(&l, &l2));
    assert_true(tlbf_function_equal(&k, &k2));
    assert_false(tlbf_function_equal(&l, &k));
    l2.c[1] = nextafter(l2.c[1], 1.0);
    assert_false(tlbf_function_equal(&l, &l2));
    k2.scale = 3.0000000000000004;
    assert_false(tlbf_function_equal(&k, &k2));
    tlbf_function_free(&l);
    tlbf_function_free(&l2);
    tlbf_function_free(&k);
    tlbf_function_free(&k2);
    assert_null(k.c);
}

static void test_scale_and_copy_spline(void **state)
{
    (void)state;
    tlbf_function f, g;
    tlbf_error err;
    make_knots(&f, TLBF_FN_SIMM_SPLINE, KN, kx, ky);
    assert_int_equal(tlbf_function_prepare(&f, &err), 0);
    assert_int_equal(tlbf_function_copy(&g, &f, &err), 0);
    assert_true(tlbf_function_equal(&f, &g));
    assert_true(g.work != NULL && g.work != f.work);
    g.scale = -0.5;
    assert_false(tlbf_function_equal(&f, &g));
    for (int i = 0; i < KP; ++i) {
        const double t = kpts[i];
        assert_near(val1(&g, t) + 0.5 * val1(&f, t), 0.0, 1e-15);
        for (int k = 1; k <= 3; ++k)
            assert_near(der1(&g, t, k) + 0.5 * der1(&f, t, k), 0.0, 1e-14);
    }
    /* re-preparing is idempotent and leaks nothing */
    assert_int_equal(tlbf_function_prepare(&f, &err), 0);
    assert_near(val1(&f, 0.3) + 2.0 * val1(&g, 0.3), 0.0, 1e-15);
    tlbf_function_free(&f);
    tlbf_function_free(&g);
}

static void expect_prepare_error(tlbf_function *f, int code, const char *needle)
{
    tlbf_error err;
    tlbf_error_clear(&err);
    const int rc = tlbf_function_prepare(f, &err);
    if (rc != code || !strstr(err.message, needle)) {
        print_error("expected code %d and '%s', got %d '%s'\n", code, needle, rc, err.message);
        fail();
    }
    assert_null(f->work);
    tlbf_function_free(f);
}

static void test_bad_input(void **state)
{
    (void)state;
    tlbf_function f;
    const double xbad[3] = {0.0, 1.0, 1.0}, y3[3] = {0, 1, 2};
    make_knots(&f, TLBF_FN_NATURAL_CUBIC_SPLINE, 3, xbad, y3);
    expect_prepare_error(&f, TLBF_EINVAL, "strictly increasing, but x[2] = 1 <= x[1] = 1");
    const double xdec[3] = {0.0, 2.0, 1.0};
    make_knots(&f, TLBF_FN_SIMM_SPLINE, 3, xdec, y3);
    expect_prepare_error(&f, TLBF_EINVAL, "simm_spline function: knots must be strictly");
    const double xnan[3] = {0.0, NAN, 1.0};
    make_knots(&f, TLBF_FN_PIECEWISE_LINEAR, 3, xnan, y3);
    expect_prepare_error(&f, TLBF_ENUMERIC, "x[1] is nan");
    const double x3[3] = {0, 1, 2}, yinf[3] = {0, INFINITY, 2};
    make_knots(&f, TLBF_FN_SIMM_SPLINE, 3, x3, yinf);
    expect_prepare_error(&f, TLBF_ENUMERIC, "y[1] is inf");
    make_knots(&f, TLBF_FN_SIMM_SPLINE, 3, x3, y3);
    f.n = 0;
    expect_prepare_error(&f, TLBF_EINVAL, "needs at least one knot (n = 0)");
    make_knots(&f, TLBF_FN_SIMM_SPLINE, 3, x3, y3);
    f.n_args = 2;
    expect_prepare_error(&f, TLBF_EINVAL, "takes exactly 1 argument, not 2");
    make_knots(&f, TLBF_FN_SIMM_SPLINE, 3, x3, y3);
    f.scale = NAN;
    expect_prepare_error(&f, TLBF_ENUMERIC, "scale nan is not finite");
    const double c2[2] = {1.0, 2.0};
    make_coeffs(&f, TLBF_FN_LINEAR, 2, 2, c2);
    expect_prepare_error(&f, TLBF_EINVAL, "2 coefficients for 2 arguments (needs 3");
    const double cnan[2] = {1.0, NAN};
    make_coeffs(&f, TLBF_FN_POLYNOMIAL, 1, 2, cnan);
    expect_prepare_error(&f, TLBF_ENUMERIC, "coefficient 1 is nan");
    make_coeffs(&f, TLBF_FN_POLYNOMIAL, 1, 2, c2);
    f.type = (tlbf_function_type)17;
    expect_prepare_error(&f, TLBF_EINVAL, "unknown type 17");
    memset(&f, 0, sizeof f);
    f.type = TLBF_FN_CONSTANT;
    f.n = 1;
    f.scale = 1;
    expect_prepare_error(&f, TLBF_EINVAL, "no coefficients");
    /* unprepared splines evaluate to NaN rather than reading garbage */
    make_knots(&f, TLBF_FN_SIMM_SPLINE, 3, x3, y3);
    assert_true(isnan(val1(&f, 0.5)));
    tlbf_function_free(&f);
}

/* Third divided difference f[x0..x3] (Newton's table). */
static double divided3(const double *x, const double *y)
{
    double d1[3], d2[2];
    for (int i = 0; i < 3; ++i)
        d1[i] = (y[i + 1] - y[i]) / (x[i + 1] - x[i]);
    for (int i = 0; i < 2; ++i)
        d2[i] = (d1[i + 1] - d1[i]) / (x[i + 2] - x[i]);
    return (d2[1] - d2[0]) / (x[3] - x[0]);
}

/* The FMM end conditions themselves: the third derivative on the first (last)
 * segment equals 6 f[x0..x3] (6 f[x_{n-4}..x_{n-1}]) for data that is not a
 * cubic. */
static void test_simm_end_conditions(void **state)
{
    (void)state;
    tlbf_function f;
    tlbf_error err;
    make_knots(&f, TLBF_FN_SIMM_SPLINE, KN, kx, ky);
    assert_int_equal(tlbf_function_prepare(&f, &err), 0);
    const double lo = 6.0 * divided3(kx, ky);
    const double hi = 6.0 * divided3(kx + KN - 4, ky + KN - 4);
    assert_near(der1(&f, 0.5 * (kx[0] + kx[1]), 3), lo, 1e-10 * fmax(1.0, fabs(lo)));
    assert_near(der1(&f, 0.5 * (kx[KN - 2] + kx[KN - 1]), 3), hi, 1e-10 * fmax(1.0, fabs(hi)));
    /* and they are not natural: the second derivative at the ends is not 0 */
    assert_true(fabs(der1(&f, kx[0], 2)) > 1e-3);
    tlbf_function_free(&f);
}

/* The stored coefficients reproduce GSL's own cspline evaluation. */
static void test_natural_matches_gsl_eval(void **state)
{
    (void)state;
    tlbf_function f;
    tlbf_error err;
    make_knots(&f, TLBF_FN_NATURAL_CUBIC_SPLINE, KN, kx, ky);
    assert_int_equal(tlbf_function_prepare(&f, &err), 0);
    gsl_interp *g = gsl_interp_alloc(gsl_interp_cspline, KN);
    assert_non_null(g);
    assert_int_equal(gsl_interp_init(g, kx, ky, KN), 0);
    for (int i = 0; i <= 400; ++i) {
        const double t = kx[0] + (kx[KN - 1] - kx[0]) * i / 400.0;
        assert_near(val1(&f, t), gsl_interp_eval(g, kx, ky, t, NULL), 1e-14);
        assert_near(der1(&f, t, 1), gsl_interp_eval_deriv(g, kx, ky, t, NULL), 1e-13);
        assert_near(der1(&f, t, 2), gsl_interp_eval_deriv2(g, kx, ky, t, NULL), 1e-12);
    }
    /* beyond the ends: the tangent line at the end knot */
    const double s0 = gsl_interp_eval_deriv(g, kx, ky, kx[0], NULL);
    assert_near(val1(&f, kx[0] - 0.3), (ky[0] - 0.3 * s0), 1e-14);
    gsl_interp_free(g);
    tlbf_function_free(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_splines_interpolate_and_fd),
        cmocka_unit_test(test_natural_end_condition_and_gsl),
        cmocka_unit_test(test_natural_closed_form),
        cmocka_unit_test(test_simm_reproduces_cubic),
        cmocka_unit_test(test_simm_end_conditions),
        cmocka_unit_test(test_natural_matches_gsl_eval),
        cmocka_unit_test(test_few_knots),
        cmocka_unit_test(test_piecewise_linear_extrapolation),
        cmocka_unit_test(test_polynomial_linear_constant),
        cmocka_unit_test(test_scale_and_copy_spline),
        cmocka_unit_test(test_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
