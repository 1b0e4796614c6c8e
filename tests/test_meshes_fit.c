/* test_meshes_fit.c - wrap-surface fitting (tlbf_mesh_fit_shape) recovers
 * the parameters of noisy sampled spheres, cylinders, ellipsoids and tori
 * (rotated, moved, partly sampled, with outliers) to within the noise; the
 * residual it reports matches the noise drawn; regions and landmarks; the
 * errors for too few points and NaN points; closest point and winding
 * number against closed forms. */
#include "tlbf_mesh.h"
#include "tlbf_test_util.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

typedef struct truth {
    tlbf_wrap_type shape;
    double c[3], R[9];
    double radius, ring, radii[3], length;
} truth;

static void rot_xyz(const double q[3], double R[9])
{
    tlbf_rotation_from_xyz(q, R);
}

static void to_world(const truth *t, const double l[3], double w[3])
{
    for (int i = 0; i < 3; ++i)
        w[i] = t->c[i] + t->R[i] * l[0] + t->R[i + 3] * l[1] + t->R[i + 6] * l[2];
}

/* n points on the surface (local surface point + sigma * normal noise),
 * a fraction `outliers` of them moved off by 10..30 sigma-scale distances;
 * theta_max limits the sphere/ellipsoid to a cap about +z. */
static double *sample(const truth *t, int n, double sigma, double outliers, double theta_max,
                      gsl_rng *rng)
{
    double *p = malloc(3 * (size_t)n * sizeof *p);
    assert_non_null(p);
    for (int k = 0; k < n; ++k) {
        double l[3], nrm[3];
        if (t->shape == TLBF_WRAP_SPHERE || t->shape == TLBF_WRAP_ELLIPSOID) {
            const double ct = 1 - (1 - cos(theta_max)) * gsl_rng_uniform(rng),
                         st = sqrt(1 - ct * ct), ph = 2 * PI * gsl_rng_uniform(rng);
            const double u[3] = {st * cos(ph), st * sin(ph), ct};
            const double *e = t->shape == TLBF_WRAP_SPHERE
                ? (const double[3]){t->radius, t->radius, t->radius}
                : t->radii;
            double s = 0;
            for (int i = 0; i < 3; ++i)
                s += (u[i] / e[i]) * (u[i] / e[i]);
            s = sqrt(s);
            double nn = 0;
            for (int i = 0; i < 3; ++i) {
                l[i] = u[i] / s;
                nrm[i] = l[i] / (e[i] * e[i]);
                nn += nrm[i] * nrm[i];
            }
            for (int i = 0; i < 3; ++i)
                nrm[i] /= sqrt(nn);
        } else if (t->shape == TLBF_WRAP_CYLINDER) {
            const double th = 2 * PI * gsl_rng_uniform(rng),
                         z = t->length * (gsl_rng_uniform(rng) - 0.5);
            nrm[0] = cos(th), nrm[1] = sin(th), nrm[2] = 0;
            l[0] = t->radius * nrm[0], l[1] = t->radius * nrm[1], l[2] = z;
        } else {
            const double u = 2 * PI * gsl_rng_uniform(rng), v = 2 * PI * gsl_rng_uniform(rng);
            nrm[0] = cos(v) * cos(u), nrm[1] = cos(v) * sin(u), nrm[2] = sin(v);
            l[0] = (t->ring + t->radius * cos(v)) * cos(u);
            l[1] = (t->ring + t->radius * cos(v)) * sin(u);
            l[2] = t->radius * sin(v);
        }
        double off = gsl_ran_gaussian(rng, sigma);
        if (gsl_rng_uniform(rng) < outliers) off = (0.1 + 0.2 * gsl_rng_uniform(rng)) * t->radius;
        for (int i = 0; i < 3; ++i)
            l[i] += off * nrm[i];
        to_world(t, l, p + 3 * k);
    }
    return p;
}

static tlbf_mesh_fit fit_ok(const double *p, int n, tlbf_wrap_type shape)
{
    tlbf_mesh_fit f;
    tlbf_error err = {0};
    int rc = tlbf_mesh_fit_shape(p, n, shape, &f, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    return f;
}

static double dist3(const double a[3], const double b[3])
{
    return sqrt(pow(a[0] - b[0], 2) + pow(a[1] - b[1], 2) + pow(a[2] - b[2], 2));
}

/* angle between the axes (columns 2), either direction */
static double axis_angle(const double A[9], const double B[9])
{
    const double d = fabs(A[6] * B[6] + A[7] * B[7] + A[8] * B[8]);
    return acos(fmin(1.0, d));
}

static void make_truth(truth *t, tlbf_wrap_type shape)
{
    memset(t, 0, sizeof *t);
    t->shape = shape;
    const double q[3] = {0.4, -1.1, 2.3}, c[3] = {0.012, -0.31, 0.024};
    rot_xyz(q, t->R);
    memcpy(t->c, c, sizeof c);
}

/* Sphere: a 100-degree cap of radius 24 mm (a humeral head), 0.1 mm noise,
 * 10% outliers: centre and radius within the noise. */
static void test_fit_sphere(void **state)
{
    (void)state;
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 1);
    truth t;
    make_truth(&t, TLBF_WRAP_SPHERE);
    t.radius = 0.024;
    const double sigma = 1e-4;
    const int n = 2000;
    double *p = sample(&t, n, sigma, 0.1, 100 * PI / 180, rng);
    tlbf_mesh_fit f = fit_ok(p, n, TLBF_WRAP_SPHERE);
    assert_near(f.radius, t.radius, sigma);
    assert_near(dist3(f.center, t.c), 0.0, sigma);
    /* the robust scale sees the noise, not the outliers */
    assert_near_rel(f.sigma, sigma, 0.15, 0);
    assert_near_rel(f.inlier_rms, sigma, 0.15, 0);
    assert_true(f.n_inliers > 0.85 * n && f.n_inliers < 0.95 * n);
    free(p);
    gsl_rng_free(rng);
}

/* Cylinder: radius 8 mm, 40 mm long, arbitrary axis, 0.05 mm noise, 5%
 * outliers: axis, radius, axial centre and length within the noise. */
static void test_fit_cylinder(void **state)
{
    (void)state;
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 2);
    truth t;
    make_truth(&t, TLBF_WRAP_CYLINDER);
    t.radius = 0.008;
    t.length = 0.04;
    const double sigma = 5e-5;
    const int n = 3000;
    double *p = sample(&t, n, sigma, 0.05, 0, rng);
    tlbf_mesh_fit f = fit_ok(p, n, TLBF_WRAP_CYLINDER);
    assert_near(f.radius, t.radius, sigma);
    assert_near(axis_angle(f.R, t.R), 0.0, sigma / t.length);
    /* the centre lies on the axis at the middle of the points */
    assert_near(dist3(f.center, t.c), 0.0, 10 * sigma);
    assert_near(f.length, t.length, t.length * 0.01);
    assert_near_rel(f.sigma, sigma, 0.15, 0);
    free(p);
    gsl_rng_free(rng);
}

/* Ellipsoid: semi-axes 30, 20, 12 mm, the whole surface, 0.05 mm noise, 5%
 * outliers: centre, each semi-axis and its direction within the noise. */
static void test_fit_ellipsoid(void **state)
{
    (void)state;
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 3);
    truth t;
    make_truth(&t, TLBF_WRAP_ELLIPSOID);
    t.radii[0] = 0.03, t.radii[1] = 0.02, t.radii[2] = 0.012;
    const double sigma = 5e-5;
    const int n = 3000;
    double *p = sample(&t, n, sigma, 0.05, PI, rng);
    tlbf_mesh_fit f = fit_ok(p, n, TLBF_WRAP_ELLIPSOID);
    assert_near(dist3(f.center, t.c), 0.0, sigma);
    for (int i = 0; i < 3; ++i) {
        /* the fitted axis with this semi-axis's length */
        int j = 0;
        for (int k = 1; k < 3; ++k)
            if (fabs(f.radii[k] - t.radii[i]) < fabs(f.radii[j] - t.radii[i])) j = k;
        assert_near(f.radii[j], t.radii[i], sigma);
        const double d = fabs(f.R[3 * j] * t.R[3 * i] + f.R[3 * j + 1] * t.R[3 * i + 1] +
                              f.R[3 * j + 2] * t.R[3 * i + 2]);
        assert_near(acos(fmin(1.0, d)), 0.0, 10 * sigma / t.radii[2]);
    }
    assert_near_rel(f.sigma, sigma, 0.15, 0);
    /* rotation_xyz reproduces R */
    double R[9];
    tlbf_rotation_from_xyz(f.rotation_xyz, R);
    for (int k = 0; k < 9; ++k)
        assert_near(R[k], f.R[k], 1e-12);
    free(p);
    gsl_rng_free(rng);
}

/* Torus: ring 30 mm, tube 10 mm, 0.05 mm noise: every size and the axis. */
static void test_fit_torus(void **state)
{
    (void)state;
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 4);
    truth t;
    make_truth(&t, TLBF_WRAP_TORUS);
    t.ring = 0.03;
    t.radius = 0.01;
    const double sigma = 5e-5;
    const int n = 3000;
    double *p = sample(&t, n, sigma, 0.0, 0, rng);
    tlbf_mesh_fit f = fit_ok(p, n, TLBF_WRAP_TORUS);
    assert_near(f.ring_radius, t.ring, sigma);
    assert_near(f.radius, t.radius, sigma);
    assert_near(dist3(f.center, t.c), 0.0, sigma);
    assert_near(axis_angle(f.R, t.R), 0.0, sigma / t.ring);
    assert_near_rel(f.rms, sigma, 0.1, 0);
    free(p);
    gsl_rng_free(rng);
}

/* The distance the fit reports is the orthogonal one: for an ellipsoid,
 * against points moved a known distance along the normal. */
static void test_fit_distance(void **state)
{
    (void)state;
    tlbf_mesh_fit f;
    memset(&f, 0, sizeof f);
    f.shape = TLBF_WRAP_ELLIPSOID;
    f.radii[0] = 3, f.radii[1] = 2, f.radii[2] = 1;
    f.R[0] = f.R[4] = f.R[8] = 1;
    for (int k = 0; k < 50; ++k) {
        const double th = 0.3 + 0.05 * k, ph = 0.7 * k;
        double q[3] = {3 * sin(th) * cos(ph), 2 * sin(th) * sin(ph), cos(th)}, nrm[3], nn = 0;
        for (int i = 0; i < 3; ++i) {
            nrm[i] = q[i] / (f.radii[i] * f.radii[i]);
            nn += nrm[i] * nrm[i];
        }
        /* outside any distance; inside less than the smallest curvature radius */
        const double off[2] = {0.7, -0.1};
        for (int s = 0; s < 2; ++s) {
            double p[3];
            for (int i = 0; i < 3; ++i)
                p[i] = q[i] + off[s] * nrm[i] / sqrt(nn);
            assert_near(tlbf_mesh_fit_distance(&f, p), off[s], 1e-9);
        }
    }
}

static void test_fit_errors(void **state)
{
    (void)state;
    double p[3 * 20] = {0};
    for (int k = 0; k < 20; ++k) {
        p[3 * k] = cos(k), p[3 * k + 1] = sin(k), p[3 * k + 2] = 0.1 * k;
    }
    tlbf_mesh_fit f;
    tlbf_error err = {0};
    assert_int_equal(tlbf_mesh_fit_shape(p, 7, TLBF_WRAP_SPHERE, &f, &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "fit: the region holds 7 points; a sphere fit needs at least 8");
    assert_int_equal(tlbf_mesh_fit_shape(p, 17, TLBF_WRAP_ELLIPSOID, &f, &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "fit: the region holds 17 points; an ellipsoid fit needs at least 18");
    p[3 * 5 + 1] = NAN;
    assert_int_equal(tlbf_mesh_fit_shape(p, 20, TLBF_WRAP_CYLINDER, &f, &err), TLBF_ENUMERIC);
    assert_string_equal(err.message, "fit: point 5 has a NaN or infinite coordinate");
    double same[3 * 10];
    for (int k = 0; k < 30; ++k)
        same[k] = 1.5;
    assert_int_equal(tlbf_mesh_fit_shape(same, 10, TLBF_WRAP_SPHERE, &f, &err), TLBF_ENUMERIC);
    assert_string_equal(err.message, "fit: the 10 points are all the same point or too far apart");
}

/* A UV sphere as a mesh, for the queries. */
static void uv_sphere(tlbf_mesh *m, double r, int n)
{
    const int seg = 2 * n;
    m->n_vertices = 2 + (n - 1) * seg;
    m->n_triangles = 2 * seg * (n - 1);
    m->vertices = malloc(3 * (size_t)m->n_vertices * sizeof(double));
    m->triangles = malloc(3 * (size_t)m->n_triangles * sizeof(int));
    assert_non_null(m->vertices);
    assert_non_null(m->triangles);
    int v = 0, t = 0;
    m->vertices[0] = 0, m->vertices[1] = 0, m->vertices[2] = r;
    ++v;
    for (int i = 1; i < n; ++i)
        for (int j = 0; j < seg; ++j, ++v) {
            const double th = PI * i / n, ph = 2 * PI * j / seg;
            m->vertices[3 * v] = r * sin(th) * cos(ph);
            m->vertices[3 * v + 1] = r * sin(th) * sin(ph);
            m->vertices[3 * v + 2] = r * cos(th);
        }
    m->vertices[3 * v] = 0, m->vertices[3 * v + 1] = 0, m->vertices[3 * v + 2] = -r;
    const int bottom = v;
#define RING(i, j) (1 + ((i)-1) * seg + ((j) % seg))
#define TRI(a, b, c)                                                                               \
    (m->triangles[3 * t] = (a), m->triangles[3 * t + 1] = (b), m->triangles[3 * t + 2] = (c), ++t)
    for (int j = 0; j < seg; ++j) {
        TRI(0, RING(1, j), RING(1, j + 1));
        TRI(bottom, RING(n - 1, j + 1), RING(n - 1, j));
    }
    for (int i = 1; i < n - 1; ++i)
        for (int j = 0; j < seg; ++j) {
            TRI(RING(i, j), RING(i + 1, j), RING(i + 1, j + 1));
            TRI(RING(i, j), RING(i + 1, j + 1), RING(i, j + 1));
        }
#undef TRI
#undef RING
}

/* Closest point on a fine sphere: distance |p| - r to the tessellation's
 * accuracy (r (1 - cos(pi/2n)) ); the winding number 1 inside, 0 outside;
 * a region and the sphere fit to its vertices. */
static void test_queries_on_sphere(void **state)
{
    (void)state;
    tlbf_mesh m;
    const double r = 0.02;
    const int n = 64;
    uv_sphere(&m, r, n);
    const double sag = r * (1 - cos(PI / n));
    const double pts[4][3] = {
        {0.05, 0.01, -0.02}, {0.001, 0.002, 0.003}, {0, 0, 0.03}, {-0.011, 0.013, 0.004}};
    for (int k = 0; k < 4; ++k) {
        const double norm =
            sqrt(pts[k][0] * pts[k][0] + pts[k][1] * pts[k][1] + pts[k][2] * pts[k][2]);
        double x[3], d;
        int tri;
        tlbf_error err = {0};
        assert_int_equal(tlbf_mesh_closest_point(&m, pts[k], x, &d, &tri, &err), 0);
        assert_near(d, fabs(norm - r), sag);
        assert_near(sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]), r, sag);
        const double w = tlbf_mesh_winding_number(&m, pts[k]);
        assert_near(w, norm < r ? 1.0 : 0.0, 1e-9);
    }
    /* a ball region about the north pole and the sphere fitted to it */
    tlbf_mesh_region region;
    tlbf_error err = {0};
    assert_int_equal(tlbf_mesh_region_parse("ball:0,0,0.02,0.015", NULL, 0, &region, &err), 0);
    double *p;
    int np;
    assert_int_equal(tlbf_mesh_region_points(&m, &region, &p, &np, &err), 0);
    for (int k = 0; k < np; ++k)
        assert_true(dist3(p + 3 * k, (const double[3]){0, 0, 0.02}) <= 0.015);
    assert_true(np > 100);
    tlbf_mesh_fit f = fit_ok(p, np, TLBF_WRAP_SPHERE);
    /* the vertices lie on the sphere exactly */
    assert_near(f.radius, r, 1e-9);
    assert_near(dist3(f.center, (const double[3]){0, 0, 0}), 0.0, 1e-9);
    free(p);
    tlbf_mesh_free(&m);
}

static void test_region_errors(void **state)
{
    (void)state;
    tlbf_mesh_region r;
    tlbf_error err = {0};
    tlbf_mesh_landmark lm[2] = {{"head", {0, 0, 0}}, {"trochlea", {0, -0.3, 0}}};
    assert_int_equal(tlbf_mesh_region_parse("box:0,0,0,1,1", NULL, 0, &r, &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "region 'box:0,0,0,1,1': box needs six numbers "
                        "XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX");
    assert_int_equal(tlbf_mesh_region_parse("ball:0,0,0,-1", NULL, 0, &r, &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "region 'ball:0,0,0,-1': ball needs X,Y,Z,RADIUS with a positive radius");
    assert_int_equal(tlbf_mesh_region_parse("near:capitulum,0.01", lm, 2, &r, &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "region 'near:capitulum,0.01': no landmark 'capitulum' in "
                        "the landmarks given (head, trochlea)");
    assert_int_equal(tlbf_mesh_region_parse("cube:1", NULL, 0, &r, &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "region 'cube:1': expected all, box:..., ball:... or "
                        "near:... (docs/meshes.md)");
    assert_int_equal(tlbf_mesh_region_parse("near:head+trochlea,0.02", lm, 2, &r, &err), 0);
    assert_int_equal(r.n_centers, 2);
    assert_near(r.centers[1][1], -0.3, 0);
    assert_near(r.radius, 0.02, 0);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fit_sphere),        cmocka_unit_test(test_fit_cylinder),
        cmocka_unit_test(test_fit_ellipsoid),     cmocka_unit_test(test_fit_torus),
        cmocka_unit_test(test_fit_distance),      cmocka_unit_test(test_fit_errors),
        cmocka_unit_test(test_queries_on_sphere), cmocka_unit_test(test_region_errors),
    };
    (void)argc;
    (void)argv;
    return cmocka_run_group_tests(tests, NULL, NULL);
}
