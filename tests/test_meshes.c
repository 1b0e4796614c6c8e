/* test_meshes.c - reading and measuring meshes (meshes/tlbf_mesh.h) against
 * closed forms: a box (rotated and shifted, for the products of inertia),
 * tessellated spheres and tori converging at the rate their tessellation
 * predicts; the same mesh written by hand in every text format assimp reads
 * and as .vtp in ascii, binary and compressed layouts; arm26's humerus from
 * its .vtp and its STL twin; the error messages of bad files. */
#define _POSIX_C_SOURCE 200809L /* strdup */
#include "tlbf_mesh.h"
#include "tlbf_test_util.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#define PI 3.14159265358979323846

/* ------------------------------------------------------------ builders */

typedef struct built {
    tlbf_mesh m;
    int nv, nt;
} built;

static void built_init(built *b, int max_v, int max_t)
{
    memset(b, 0, sizeof *b);
    b->m.vertices = malloc(3 * (size_t)max_v * sizeof(double));
    b->m.triangles = malloc(3 * (size_t)max_t * sizeof(int));
    assert_non_null(b->m.vertices);
    assert_non_null(b->m.triangles);
}

static int add_vertex(built *b, double x, double y, double z)
{
    b->m.vertices[3 * b->nv] = x;
    b->m.vertices[3 * b->nv + 1] = y;
    b->m.vertices[3 * b->nv + 2] = z;
    b->m.n_vertices = b->nv + 1;
    return b->nv++;
}

static void add_triangle(built *b, int i, int j, int k)
{
    b->m.triangles[3 * b->nt] = i;
    b->m.triangles[3 * b->nt + 1] = j;
    b->m.triangles[3 * b->nt + 2] = k;
    b->m.n_triangles = ++b->nt;
}

/* A box of half sizes h, outward normals, rotated by R (column-major) and
 * moved to c. */
static void make_box(built *b, const double h[3], const double R[9], const double c[3])
{
    built_init(b, 8, 12);
    for (int v = 0; v < 8; ++v) {
        const double l[3] = {(v & 1) ? h[0] : -h[0], (v & 2) ? h[1] : -h[1],
                             (v & 4) ? h[2] : -h[2]};
        double g[3];
        for (int i = 0; i < 3; ++i)
            g[i] = c[i] + R[i] * l[0] + R[i + 3] * l[1] + R[i + 6] * l[2];
        add_vertex(b, g[0], g[1], g[2]);
    }
    /* faces as quads (outward, counter-clockwise seen from outside) */
    static const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                    {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (int f = 0; f < 6; ++f) {
        add_triangle(b, quads[f][0], quads[f][1], quads[f][2]);
        add_triangle(b, quads[f][0], quads[f][2], quads[f][3]);
    }
}

/* A UV sphere of radius r: n rings, 2n segments, poles shared. */
static void make_sphere(built *b, double r, int n)
{
    built_init(b, 2 + (n - 1) * 2 * n, 4 * n * n);
    const int seg = 2 * n;
    int top = add_vertex(b, 0, 0, r);
    for (int i = 1; i < n; ++i)
        for (int j = 0; j < seg; ++j) {
            double th = PI * i / n, ph = 2 * PI * j / seg;
            add_vertex(b, r * sin(th) * cos(ph), r * sin(th) * sin(ph), r * cos(th));
        }
    int bottom = add_vertex(b, 0, 0, -r);
#define RING(i, j) (1 + ((i)-1) * seg + ((j) % seg))
    for (int j = 0; j < seg; ++j) {
        add_triangle(b, top, RING(1, j), RING(1, j + 1));
        add_triangle(b, bottom, RING(n - 1, j + 1), RING(n - 1, j));
    }
    for (int i = 1; i < n - 1; ++i)
        for (int j = 0; j < seg; ++j) {
            add_triangle(b, RING(i, j), RING(i + 1, j), RING(i + 1, j + 1));
            add_triangle(b, RING(i, j), RING(i + 1, j + 1), RING(i, j + 1));
        }
#undef RING
}

/* A torus about z: centre-line radius R, tube radius r, n x m quads. */
static void make_torus(built *b, double R, double r, int n, int m)
{
    built_init(b, n * m, 2 * n * m);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < m; ++j) {
            double u = 2 * PI * i / n, v = 2 * PI * j / m;
            add_vertex(b, (R + r * cos(v)) * cos(u), (R + r * cos(v)) * sin(u), r * sin(v));
        }
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < m; ++j) {
            int a = i * m + j, bb = ((i + 1) % n) * m + j, c = ((i + 1) % n) * m + (j + 1) % m,
                d = i * m + (j + 1) % m;
            add_triangle(b, a, bb, c);
            add_triangle(b, a, c, d);
        }
}

static void measure_ok(const tlbf_mesh *m, double density, tlbf_mesh_properties *p)
{
    tlbf_error err = {0};
    int rc = tlbf_mesh_measure(m, density, p, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
}

/* ----------------------------------------------------------- closed forms */

static void test_box(void **state)
{
    (void)state;
    const double h[3] = {0.1, 0.2, 0.35}, c[3] = {0.3, -0.4, 1.2};
    double R[9];
    const double angles[3] = {0.3, -0.7, 1.1};
    tlbf_rotation_from_xyz(angles, R);
    built b;
    make_box(&b, h, R, c);
    tlbf_mesh_properties p;
    const double rho = 1900.0;
    measure_ok(&b.m, rho, &p);
    assert_int_equal(p.closed, 1);
    assert_int_equal(p.oriented, 1);
    assert_int_equal(p.volume_valid, 1);
    assert_int_equal(p.boundary_edges + p.misoriented_edges + p.degenerate_triangles, 0);
    const double a = 2 * h[0], bb = 2 * h[1], cc = 2 * h[2], V = a * bb * cc;
    assert_near_rel(p.volume, V, 1e-13, 0.0);
    assert_near_rel(p.area, 2 * (a * bb + a * cc + bb * cc), 1e-13, 0.0);
    const double M = rho * V;
    assert_near_rel(p.mass, M, 1e-13, 0.0);
    for (int i = 0; i < 3; ++i) {
        assert_near(p.centroid[i], c[i], 1e-14);
        assert_near(p.mass_center[i], c[i], 1e-14);
    }
    /* I = R diag(Ib) R^T, and OpenSim's products are the tensor entries */
    const double Ib[3] = {M / 12 * (bb * bb + cc * cc), M / 12 * (a * a + cc * cc),
                          M / 12 * (a * a + bb * bb)};
    double I[3][3];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            I[i][j] = 0;
            for (int k = 0; k < 3; ++k)
                I[i][j] += R[i + 3 * k] * Ib[k] * R[j + 3 * k];
        }
    const double expect[6] = {I[0][0], I[1][1], I[2][2], I[0][1], I[0][2], I[1][2]};
    for (int k = 0; k < 6; ++k)
        assert_near(p.inertia[k], expect[k], 1e-13 * Ib[2]);
    tlbf_mesh_free(&b.m);
}

/* Two axis-aligned boxes in one mesh: the outer one outward, the second
 * (half sizes h2 about c2) outward or, with reverse, inside-out. */
static void make_two_boxes(built *b, const double h1[3], const double c1[3], const double h2[3],
                           const double c2[3], int reverse)
{
    static const double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    built one, two;
    make_box(&one, h1, I3, c1);
    make_box(&two, h2, I3, c2);
    built_init(b, 16, 24);
    for (int v = 0; v < 8; ++v)
        add_vertex(b, one.m.vertices[3 * v], one.m.vertices[3 * v + 1], one.m.vertices[3 * v + 2]);
    for (int v = 0; v < 8; ++v)
        add_vertex(b, two.m.vertices[3 * v], two.m.vertices[3 * v + 1], two.m.vertices[3 * v + 2]);
    for (int t = 0; t < 12; ++t)
        add_triangle(b, one.m.triangles[3 * t], one.m.triangles[3 * t + 1],
                     one.m.triangles[3 * t + 2]);
    for (int t = 0; t < 12; ++t) {
        const int *v = two.m.triangles + 3 * t;
        if (reverse)
            add_triangle(b, 8 + v[0], 8 + v[2], 8 + v[1]);
        else
            add_triangle(b, 8 + v[0], 8 + v[1], 8 + v[2]);
    }
    tlbf_mesh_free(&one.m);
    tlbf_mesh_free(&two.m);
}

/* The second moments (xx yy zz xy xz yz) of a uniform box about the point p. */
static void box_second_moments(double M, const double h[3], const double c[3], const double p[3],
                               double out[6])
{
    const double d[3] = {c[0] - p[0], c[1] - p[1], c[2] - p[2]};
    for (int i = 0; i < 3; ++i)
        out[i] = M * (h[i] * h[i] / 3.0 + d[i] * d[i]);
    out[3] = M * d[0] * d[1];
    out[4] = M * d[0] * d[2];
    out[5] = M * d[1] * d[2];
}

/* A hollow bone (its cavity an inside-out surface within the outer one) has
 * the exact properties of outer minus cavity. A closed, oriented surface
 * that bounds no solid (an inside-out box outside the other: a negative
 * mass) or whose volume is rounding (a box minus its copy moved by 1e-9, as
 * fuzz_vtp found with moments of -2.5e17) is an error, never numbers that
 * break the triangle inequality. */
static void test_hollow_and_signed_solids(void **state)
{
    (void)state;
    const double rho = 1500.0;
    const double h1[3] = {0.3, 0.25, 0.2}, c1[3] = {1.0, -2.0, 0.5};
    const double h2[3] = {0.1, 0.15, 0.05}, c2[3] = {1.1, -2.05, 0.55};
    built b;
    make_two_boxes(&b, h1, c1, h2, c2, 1);
    tlbf_mesh_properties p;
    measure_ok(&b.m, rho, &p);
    assert_int_equal(p.oriented, 1);
    const double V1 = 8 * h1[0] * h1[1] * h1[2], V2 = 8 * h2[0] * h2[1] * h2[2];
    assert_near_rel(p.volume, V1 - V2, 1e-13, 0.0);
    assert_near_rel(p.mass, rho * (V1 - V2), 1e-13, 0.0);
    double com[3];
    for (int i = 0; i < 3; ++i) {
        com[i] = (V1 * c1[i] - V2 * c2[i]) / (V1 - V2);
        assert_near(p.mass_center[i], com[i], 1e-13);
    }
    double s1[6], s2[6];
    box_second_moments(rho * V1, h1, c1, com, s1);
    box_second_moments(rho * V2, h2, c2, com, s2);
    double sm[6];
    for (int k = 0; k < 6; ++k)
        sm[k] = s1[k] - s2[k];
    const double expect[6] = {sm[1] + sm[2], sm[0] + sm[2], sm[0] + sm[1], -sm[3], -sm[4], -sm[5]};
    for (int k = 0; k < 6; ++k)
        assert_near(p.inertia[k], expect[k], 1e-12 * expect[0]);
    tlbf_mesh_free(&b.m);

    /* the inside-out box 3 m away: positive volume, negative mass there */
    tlbf_error err = {0};
    const double far[3] = {4.0, -2.0, 0.5};
    make_two_boxes(&b, h1, c1, h2, far, 1);
    assert_int_equal(tlbf_mesh_measure(&b.m, rho, &p, &err), TLBF_ENUMERIC);
    assert_non_null(strstr(err.message, "the surface bounds no solid"));
    tlbf_mesh_measure(&b.m, 0.0, &p, &err); /* without a density: the volume only */
    assert_near_rel(p.volume, V1 - V2, 1e-13, 0.0);
    tlbf_mesh_free(&b.m);

    /* a box minus its copy moved by 1e-9: the volume is rounding */
    const double moved[3] = {c1[0] + 1e-9, c1[1], c1[2] + 1e-9};
    make_two_boxes(&b, h1, c1, h1, moved, 1);
    assert_int_equal(tlbf_mesh_measure(&b.m, rho, &p, &err), TLBF_ENUMERIC);
    assert_string_equal(err.message, "mesh: the surface encloses no volume");
    assert_int_equal(tlbf_mesh_measure(&b.m, 0.0, &p, &err), TLBF_OK);
    assert_true(p.volume == 0.0);
    tlbf_mesh_free(&b.m);
}

/* Volume error of an inscribed tessellation falls as h^2: halving the
 * element size divides it by about 4. */
static void test_sphere_converges(void **state)
{
    (void)state;
    const double r = 0.025, V = 4.0 / 3.0 * PI * r * r * r;
    double prev_err = 0;
    for (int n = 8; n <= 64; n *= 2) {
        built b;
        make_sphere(&b, r, n);
        tlbf_mesh_properties p;
        measure_ok(&b.m, 1000.0, &p);
        assert_int_equal(p.oriented, 1);
        const double err = (V - p.volume) / V;
        const double I = 0.4 * p.mass * r * r;
        print_message("sphere n=%d: %d triangles, volume error %.3e, Ixx/closed form %.6f\n", n,
                      p.triangles, err, p.inertia[0] / I);
        assert_true(err > 0); /* inscribed */
        if (prev_err > 0) {
            const double ratio = prev_err / err;
            assert_true(ratio > 3.5 && ratio < 4.5);
        }
        assert_near(p.inertia[0] / I, 1.0, 4 * err + 1e-12);
        assert_near(p.inertia[3], 0.0, 1e-12 * I);
        assert_near(p.mass_center[2], 0.0, 1e-15);
        prev_err = err;
        tlbf_mesh_free(&b.m);
    }
    assert_below(prev_err, 2e-3);
}

static void test_torus(void **state)
{
    (void)state;
    const double R = 0.04, r = 0.01, V = 2 * PI * PI * R * r * r, A = 4 * PI * PI * R * r;
    double prev_err = 0;
    for (int k = 1; k <= 4; k *= 2) {
        built b;
        make_torus(&b, R, r, 48 * k, 16 * k);
        tlbf_mesh_properties p;
        measure_ok(&b.m, 1.0, &p);
        assert_int_equal(p.oriented, 1);
        const double err = fabs(p.volume - V) / V;
        const double Izz = p.mass * (R * R + 0.75 * r * r),
                     Ixx = p.mass * (0.5 * R * R + 0.625 * r * r);
        print_message("torus %dx%d: volume error %.3e, area error %.3e, Izz %.6f Ixx %.6f of the "
                      "closed forms\n",
                      48 * k, 16 * k, err, fabs(p.area - A) / A, p.inertia[2] / Izz,
                      p.inertia[0] / Ixx);
        if (prev_err > 0) assert_true(prev_err / err > 3.5 && prev_err / err < 4.5);
        assert_near(p.inertia[2] / Izz, 1.0, 4 * err);
        assert_near(p.inertia[0] / Ixx, 1.0, 4 * err);
        prev_err = err;
        tlbf_mesh_free(&b.m);
    }
}

static void test_topology_defects(void **state)
{
    (void)state;
    const double h[3] = {1, 1, 1}, c[3] = {0, 0, 0}, I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    built b;
    make_box(&b, h, I, c);
    tlbf_mesh_properties p;
    tlbf_error err;
    /* open: drop the last face's two triangles */
    b.m.n_triangles = 10;
    measure_ok(&b.m, 0.0, &p);
    assert_int_equal(p.closed, 0);
    assert_int_equal(p.boundary_edges, 4);
    assert_int_equal(p.volume_valid, 0);
    assert_int_equal(tlbf_mesh_measure(&b.m, 1000.0, &p, &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "mesh: mass properties need a closed, consistently oriented surface; this "
                        "one has 4 boundary, 0 non-manifold and 0 misoriented edges");
    /* one triangle turned round: its three edges run the same way as their
     * neighbours' */
    b.m.n_triangles = 12;
    int *t = b.m.triangles + 3 * 5, s = t[1];
    t[1] = t[2];
    t[2] = s;
    measure_ok(&b.m, 0.0, &p);
    assert_int_equal(p.closed, 1);
    assert_int_equal(p.oriented, 0);
    assert_int_equal(p.misoriented_edges, 3);
    t[2] = t[1];
    t[1] = s;
    /* a duplicate and a degenerate triangle */
    built d;
    built_init(&d, 8, 14);
    memcpy(d.m.vertices, b.m.vertices, 24 * sizeof(double));
    d.nv = d.m.n_vertices = 8;
    for (int k = 0; k < 12; ++k)
        add_triangle(&d, b.m.triangles[3 * k], b.m.triangles[3 * k + 1], b.m.triangles[3 * k + 2]);
    add_triangle(&d, b.m.triangles[2], b.m.triangles[0], b.m.triangles[1]);
    add_triangle(&d, 0, 0, 1);
    measure_ok(&d.m, 0.0, &p);
    assert_int_equal(p.duplicate_triangles, 1);
    assert_int_equal(p.degenerate_triangles, 1);
    assert_int_equal(p.nonmanifold_edges, 3);
    /* NaN coordinate, index out of range */
    d.m.vertices[4] = NAN;
    assert_int_equal(tlbf_mesh_measure(&d.m, 0.0, &p, &err), TLBF_ENUMERIC);
    assert_string_equal(err.message, "mesh: vertex 1 has a NaN or infinite coordinate");
    d.m.vertices[4] = 1;
    /* finite coordinates whose area overflows (found by fuzz_vtp) */
    for (int k = 0; k < 24; ++k)
        d.m.vertices[k] *= 1e200;
    assert_int_equal(tlbf_mesh_measure(&d.m, 0.0, &p, &err), TLBF_ENUMERIC);
    assert_non_null(strstr(err.message, "mesh: the coordinates are too large to measure"));
    for (int k = 0; k < 24; ++k)
        d.m.vertices[k] /= 1e200;
    d.m.triangles[5] = 8;
    assert_int_equal(tlbf_mesh_measure(&d.m, 0.0, &p, &err), TLBF_EINVAL);
    assert_string_equal(err.message, "mesh: triangle 1 refers to vertex 8 of 8");
    tlbf_mesh_free(&d.m);
    tlbf_mesh_free(&b.m);
}

/* --------------------------------------------------------- file formats */

static const char *tmp_path(const char *name)
{
    static char path[8][4096];
    static int k;
    k = (k + 1) % 8;
    snprintf(path[k], sizeof path[k], "%s/%s", tlbf_test_tmpdir(), name);
    return path[k];
}

static void write_file(const char *path, const void *data, size_t n)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(data, 1, n, f), n);
    fclose(f);
}

static void read_ok(const char *path, tlbf_mesh *m)
{
    tlbf_error err = {0};
    int rc = tlbf_mesh_read(path, m, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
}

/* The unit-free box 1 x 2 x 3 written by hand in the text formats assimp
 * reads, each read back to the closed-form volume and area. */
static void test_assimp_text_formats(void **state)
{
    (void)state;
    const double h[3] = {0.5, 1, 1.5}, c[3] = {1, 2, 3}, I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    built b;
    make_box(&b, h, I, c);
    char text[16384];
    int n;
    /* OBJ */
    n = 0;
    for (int v = 0; v < 8; ++v)
        n += snprintf(text + n, sizeof text - (size_t)n, "v %.17g %.17g %.17g\n",
                      b.m.vertices[3 * v], b.m.vertices[3 * v + 1], b.m.vertices[3 * v + 2]);
    for (int t = 0; t < 12; ++t)
        n += snprintf(text + n, sizeof text - (size_t)n, "f %d %d %d\n", b.m.triangles[3 * t] + 1,
                      b.m.triangles[3 * t + 1] + 1, b.m.triangles[3 * t + 2] + 1);
    const char *obj = tmp_path("box.obj");
    write_file(obj, text, (size_t)n);
    /* OFF */
    n = snprintf(text, sizeof text, "OFF\n8 12 0\n");
    for (int v = 0; v < 8; ++v)
        n += snprintf(text + n, sizeof text - (size_t)n, "%.17g %.17g %.17g\n", b.m.vertices[3 * v],
                      b.m.vertices[3 * v + 1], b.m.vertices[3 * v + 2]);
    for (int t = 0; t < 12; ++t)
        n += snprintf(text + n, sizeof text - (size_t)n, "3 %d %d %d\n", b.m.triangles[3 * t],
                      b.m.triangles[3 * t + 1], b.m.triangles[3 * t + 2]);
    const char *off = tmp_path("box.off");
    write_file(off, text, (size_t)n);
    /* PLY (ascii) */
    n = snprintf(text, sizeof text,
                 "ply\nformat ascii 1.0\nelement vertex 8\nproperty double x\nproperty double "
                 "y\nproperty double z\nelement face 12\nproperty list uchar int "
                 "vertex_indices\nend_header\n");
    for (int v = 0; v < 8; ++v)
        n += snprintf(text + n, sizeof text - (size_t)n, "%.17g %.17g %.17g\n", b.m.vertices[3 * v],
                      b.m.vertices[3 * v + 1], b.m.vertices[3 * v + 2]);
    for (int t = 0; t < 12; ++t)
        n += snprintf(text + n, sizeof text - (size_t)n, "3 %d %d %d\n", b.m.triangles[3 * t],
                      b.m.triangles[3 * t + 1], b.m.triangles[3 * t + 2]);
    const char *ply = tmp_path("box.ply");
    write_file(ply, text, (size_t)n);
    /* STL (ascii): unshared vertices, joined on reading */
    n = snprintf(text, sizeof text, "solid box\n");
    for (int t = 0; t < 12; ++t) {
        n += snprintf(text + n, sizeof text - (size_t)n, "facet normal 0 0 0\nouter loop\n");
        for (int k = 0; k < 3; ++k) {
            const double *x = b.m.vertices + 3 * b.m.triangles[3 * t + k];
            n += snprintf(text + n, sizeof text - (size_t)n, "vertex %.9g %.9g %.9g\n", x[0], x[1],
                          x[2]);
        }
        n += snprintf(text + n, sizeof text - (size_t)n, "endloop\nendfacet\n");
    }
    n += snprintf(text + n, sizeof text - (size_t)n, "endsolid box\n");
    const char *stl = tmp_path("box.stl");
    write_file(stl, text, (size_t)n);

    const char *files[] = {obj, off, ply, stl};
    for (int f = 0; f < 4; ++f) {
        tlbf_mesh m;
        read_ok(files[f], &m);
        tlbf_mesh_properties p;
        measure_ok(&m, 0.0, &p);
        print_message("%s: %d vertices, %d triangles, volume %.15g\n", strrchr(files[f], '/') + 1,
                      p.vertices, p.triangles, p.volume);
        assert_int_equal(p.triangles, 12);
        assert_int_equal(p.vertices, 8);
        assert_int_equal(p.oriented, 1);
        assert_near_rel(p.volume, 6.0, 1e-12, 0.0);
        assert_near_rel(p.area, 22.0, 1e-12, 0.0);
        for (int i = 0; i < 3; ++i)
            assert_near(p.centroid[i], c[i], 1e-12);
        tlbf_mesh_free(&m);
    }
    tlbf_mesh_free(&b.m);
}

/* ------------------------------------------------------------------ .vtp */

static size_t b64_encode(const unsigned char *in, size_t n, char *out)
{
    static const char *A = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    size_t o = 0;
    for (size_t i = 0; i < n; i += 3) {
        unsigned long w = (unsigned long)in[i] << 16;
        if (i + 1 < n) w |= (unsigned long)in[i + 1] << 8;
        if (i + 2 < n) w |= in[i + 2];
        out[o++] = A[(w >> 18) & 63];
        out[o++] = A[(w >> 12) & 63];
        out[o++] = i + 1 < n ? A[(w >> 6) & 63] : '=';
        out[o++] = i + 2 < n ? A[w & 63] : '=';
    }
    out[o] = '\0';
    return o;
}

typedef enum { VTP_ASCII, VTP_BINARY, VTP_BINARY64_JOINED, VTP_ZLIB } vtp_layout;

/* One DataArray's text in the layout (the array as doubles or int32s). */
static size_t vtp_array(char *out, vtp_layout layout, const void *data, size_t n, int is_int)
{
    const size_t bytes = n * (is_int ? 4 : 8);
    if (layout == VTP_ASCII) {
        size_t o = 0;
        for (size_t k = 0; k < n; ++k)
            o += is_int ? (size_t)sprintf(out + o, "%d ", ((const int *)data)[k])
                        : (size_t)sprintf(out + o, "%.17g ", ((const double *)data)[k]);
        return o;
    }
    unsigned char *buf = malloc(bytes + 64 + 2 * compressBound(bytes));
    assert_non_null(buf);
    size_t o = 0;
    if (layout == VTP_BINARY) { /* UInt32 count, header and data encoded apart */
        uint32_t nb = (uint32_t)bytes;
        o = b64_encode((const unsigned char *)&nb, 4, out);
        o += b64_encode(data, bytes, out + o);
    } else if (layout == VTP_BINARY64_JOINED) { /* UInt64 count, encoded together */
        uint64_t nb = bytes;
        memcpy(buf, &nb, 8);
        memcpy(buf + 8, data, bytes);
        o = b64_encode(buf, bytes + 8, out);
    } else { /* zlib blocks of 64 bytes, the last one short */
        const size_t bs = 64, nblocks = (bytes + bs - 1) / bs;
        uint32_t *head = malloc((3 + nblocks) * 4);
        unsigned char *z = buf;
        size_t zn = 0;
        head[0] = (uint32_t)nblocks;
        head[1] = (uint32_t)bs;
        head[2] = (uint32_t)(bytes % bs);
        for (size_t b = 0; b < nblocks; ++b) {
            size_t len = (b + 1 == nblocks && bytes % bs) ? bytes % bs : bs;
            uLongf cn = compressBound(len);
            assert_int_equal(compress2(z + zn, &cn, (const unsigned char *)data + b * bs, len, 6),
                             Z_OK);
            head[3 + b] = (uint32_t)cn;
            zn += cn;
        }
        o = b64_encode((const unsigned char *)head, (3 + nblocks) * 4, out);
        o += b64_encode(z, zn, out + o);
        free(head);
    }
    free(buf);
    return o;
}

/* A .vtp of mesh m in layout (points Float64, cells Int32). */
static char *vtp_text(const tlbf_mesh *m, vtp_layout layout)
{
    const size_t cap = 256 + 64 * (size_t)(m->n_vertices * 3 + m->n_triangles * 4) * 2;
    char *s = malloc(cap);
    assert_non_null(s);
    int *conn = malloc(3 * (size_t)m->n_triangles * sizeof(int)),
        *offs = malloc((size_t)m->n_triangles * sizeof(int));
    for (int t = 0; t < m->n_triangles; ++t) {
        for (int k = 0; k < 3; ++k)
            conn[3 * t + k] = m->triangles[3 * t + k];
        offs[t] = 3 * (t + 1);
    }
    const char *fmt = layout == VTP_ASCII ? "ascii" : "binary";
    size_t o = (size_t)sprintf(
        s,
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" "
        "byte_order=\"LittleEndian\" header_type=\"%s\"%s>\n<PolyData>\n<Piece "
        "NumberOfPoints=\"%d\" NumberOfPolys=\"%d\">\n<Points>\n<DataArray type=\"Float64\" "
        "NumberOfComponents=\"3\" format=\"%s\">\n",
        layout == VTP_BINARY64_JOINED ? "UInt64" : "UInt32",
        layout == VTP_ZLIB ? " compressor=\"vtkZLibDataCompressor\"" : "", m->n_vertices,
        m->n_triangles, fmt);
    o += vtp_array(s + o, layout, m->vertices, 3 * (size_t)m->n_vertices, 0);
    o += (size_t)sprintf(s + o,
                         "\n</DataArray>\n</Points>\n<Polys>\n<DataArray type=\"Int32\" "
                         "Name=\"connectivity\" format=\"%s\">\n",
                         fmt);
    o += vtp_array(s + o, layout, conn, 3 * (size_t)m->n_triangles, 1);
    o += (size_t)sprintf(s + o,
                         "\n</DataArray>\n<DataArray type=\"Int32\" Name=\"offsets\" "
                         "format=\"%s\">\n",
                         fmt);
    o += vtp_array(s + o, layout, offs, (size_t)m->n_triangles, 1);
    sprintf(s + o, "\n</DataArray>\n</Polys>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    free(conn);
    free(offs);
    return s;
}

static void test_vtp_layouts(void **state)
{
    (void)state;
    built b;
    make_sphere(&b, 0.02, 12);
    const vtp_layout layouts[] = {VTP_ASCII, VTP_BINARY, VTP_BINARY64_JOINED, VTP_ZLIB};
    const char *names[] = {"ascii", "binary", "binary UInt64 joined", "zlib"};
    for (int k = 0; k < 4; ++k) {
        char *text = vtp_text(&b.m, layouts[k]);
        const char *path = tmp_path("sphere.vtp");
        write_file(path, text, strlen(text));
        free(text);
        tlbf_mesh m;
        read_ok(path, &m);
        print_message("%s: %d vertices, %d triangles\n", names[k], m.n_vertices, m.n_triangles);
        assert_int_equal(m.n_vertices, b.m.n_vertices);
        assert_int_equal(m.n_triangles, b.m.n_triangles);
        assert_memory_equal(m.vertices, b.m.vertices, 3 * (size_t)m.n_vertices * sizeof(double));
        assert_memory_equal(m.triangles, b.m.triangles, 3 * (size_t)m.n_triangles * sizeof(int));
        tlbf_mesh_free(&m);
    }
    tlbf_mesh_free(&b.m);
}

static void expect_vtp_error(const char *name, const char *text, int code, const char *needle)
{
    const char *path = tmp_path(name);
    write_file(path, text, strlen(text));
    tlbf_mesh m;
    tlbf_error err = {0};
    int rc = tlbf_mesh_read(path, &m, &err);
    print_message("%s: %s\n", name, err.message);
    assert_int_equal(rc, code);
    assert_non_null(strstr(err.message, needle));
}

static void test_vtp_errors(void **state)
{
    (void)state;
    built b;
    make_sphere(&b, 0.02, 4);
    char *good = vtp_text(&b.m, VTP_ZLIB);
    /* a corrupt compressed block: flip characters inside the points' data */
    char *bad = strdup(good);
    char *data = strstr(bad, "format=\"binary\">\n") + 17 + 200; /* past the block header */
    for (int k = 0; k < 8; ++k)
        data[k] = data[k] == 'A' ? 'B' : 'A';
    expect_vtp_error("corrupt.vtp", bad, TLBF_EPARSE,
                     "corrupt.vtp:6: Points: a zlib block does not decompress");
    free(bad);
    /* a wrong array size: one point too many announced */
    char *wrong = strdup(good);
    char *np = strstr(wrong, "NumberOfPoints=\"");
    assert_non_null(np);
    char *q = np + 16;
    int count = atoi(q);
    char fixed[64];
    snprintf(fixed, sizeof fixed, "NumberOfPoints=\"%d\"", count + 1);
    char *rest = strdup(strchr(q, '"') + 1);
    sprintf(np, "%s%s", fixed, rest);
    free(rest);
    expect_vtp_error("wrongsize.vtp", wrong, TLBF_EPARSE, "Points: wrong array size: ");
    free(wrong);
    /* truncated in the middle */
    char *cut = strdup(good);
    cut[strlen(cut) / 2] = '\0';
    expect_vtp_error("truncated.vtp", cut, TLBF_EPARSE, "truncated.vtp:");
    free(cut);
    free(good);
    /* ascii with a bad number, NaN, an index out of range, not PolyData, appended */
    char *ascii = vtp_text(&b.m, VTP_ASCII);
    char *x = strdup(ascii);
    char *p0 = strstr(x, "NumberOfComponents=\"3\" format=\"ascii\">\n") + 39;
    p0[0] = 'x';
    expect_vtp_error("badnum.vtp", x, TLBF_EPARSE,
                     "badnum.vtp:6: Points: 78 numbers expected, fewer found (or a bad number)");
    free(x);
    x = strdup(ascii);
    p0 = strstr(x, "NumberOfComponents=\"3\" format=\"ascii\">\n") + 39;
    { /* the first number replaced by nan */
        char *with_nan = malloc(strlen(x) + 8);
        sprintf(with_nan, "%.*snan%s", (int)(p0 - x), x, strchr(p0, ' '));
        free(x);
        x = with_nan;
    }
    expect_vtp_error("nan.vtp", x, TLBF_ENUMERIC, "nan.vtp:6: Points: a NaN or infinite number");
    free(x);
    x = strdup(ascii);
    char *c0 = strstr(x, "Name=\"connectivity\" format=\"ascii\">\n") + 36;
    { /* the first index replaced by 99 (the piece has 26 points) */
        char *with_99 = malloc(strlen(x) + 8);
        sprintf(with_99, "%.*s99%s", (int)(c0 - x), x, strchr(c0, ' '));
        free(x);
        x = with_99;
    }
    expect_vtp_error("index.vtp", x, TLBF_EPARSE,
                     "Polys: a point index outside the piece's points");
    free(x);
    expect_vtp_error("unstructured.vtp",
                     "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\"></VTKFile>\n",
                     TLBF_EPARSE, "unstructured.vtp:2: not a VTK PolyData file");
    expect_vtp_error("appended.vtp",
                     "<VTKFile type=\"PolyData\"><PolyData/>\n<AppendedData "
                     "encoding=\"raw\">_</AppendedData></VTKFile>\n",
                     TLBF_EUNSUPPORTED,
                     "appended.vtp:2: AppendedData: appended arrays are not read");
    free(ascii);
    tlbf_mesh_free(&b.m);
}

static void test_bad_files(void **state)
{
    (void)state;
    /* a binary STL cut short: 80-byte header, 2 triangles announced, one given */
    unsigned char stl[80 + 4 + 50] = {0};
    stl[80] = 2;
    const char *p = tmp_path("cut.stl");
    write_file(p, stl, sizeof stl);
    tlbf_mesh m;
    tlbf_error err = {0};
    assert_int_equal(tlbf_mesh_read(p, &m, &err), TLBF_EPARSE);
    print_message("%s\n", err.message);
    assert_non_null(strstr(err.message, "cut.stl: not a mesh assimp can read: "));
    p = tmp_path("garbage.obj");
    write_file(p, "this is not a mesh\n", 19);
    assert_true(tlbf_mesh_read(p, &m, &err) < 0);
    print_message("%s\n", err.message);
    assert_non_null(strstr(err.message, "garbage.obj: "));
    assert_int_equal(tlbf_mesh_read(tmp_path("missing.stl"), &m, &err), TLBF_EIO);
    assert_non_null(strstr(err.message, "missing.stl: cannot open: "));
}

/* arm26's humerus: the .vtp of opensim-models and its binary STL twin of
 * myo_sim give the same triangles, volume and box (the STL in float32). */
static void test_humerus_vtp_and_stl(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(vtp, "arm26/Geometry/arm_r_humerus.vtp");
    TLBF_REQUIRE_DATA(stl, "arm26/geometry_stl_from_myo_sim/arm_r_humerus.stl");
    tlbf_mesh a, b;
    read_ok(vtp, &a);
    read_ok(stl, &b);
    tlbf_mesh_properties pa, pb;
    measure_ok(&a, 0.0, &pa);
    measure_ok(&b, 0.0, &pb);
    print_message("vtp: %d vertices, %d triangles, closed %d, oriented %d, volume %.9g m^3, area "
                  "%.9g m^2\n",
                  pa.vertices, pa.triangles, pa.closed, pa.oriented, pa.volume, pa.area);
    print_message("stl: %d vertices, %d triangles, closed %d, oriented %d, volume %.9g m^3, area "
                  "%.9g m^2\n",
                  pb.vertices, pb.triangles, pb.closed, pb.oriented, pb.volume, pb.area);
    assert_int_equal(pa.triangles, 588);
    assert_int_equal(pa.triangles, pb.triangles);
    assert_near_rel(pb.volume, pa.volume, 1e-5, 0.0);
    assert_near_rel(pb.area, pa.area, 1e-5, 0.0);
    for (int i = 0; i < 3; ++i) {
        assert_near(pb.bbox_min[i], pa.bbox_min[i], 1e-6);
        assert_near(pb.bbox_max[i], pa.bbox_max[i], 1e-6);
    }
    tlbf_mesh_free(&a);
    tlbf_mesh_free(&b);
}

/* `tlbf mesh info --json` on a rotated, shifted box: the keys the docs
 * promise, with the closed-form numbers; an open box asked for a mass is a
 * clear error (exit 1), a bad density a usage error (exit 2). */
static void test_cli_info(void **state)
{
    (void)state;
    const double h[3] = {0.5, 1, 1.5}, c[3] = {1, 2, 3}, I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    built b;
    make_box(&b, h, I, c);
    char text[4096];
    int n = 0;
    for (int v = 0; v < 8; ++v)
        n += snprintf(text + n, sizeof text - (size_t)n, "v %.17g %.17g %.17g\n",
                      b.m.vertices[3 * v], b.m.vertices[3 * v + 1], b.m.vertices[3 * v + 2]);
    const int closed_len = n;
    for (int t = 0; t < 12; ++t)
        n += snprintf(text + n, sizeof text - (size_t)n, "f %d %d %d\n", b.m.triangles[3 * t] + 1,
                      b.m.triangles[3 * t + 1] + 1, b.m.triangles[3 * t + 2] + 1);
    const char *obj = tmp_path("cli_box.obj");
    write_file(obj, text, (size_t)n);
    char cmd[8192], *out = NULL;
    snprintf(cmd, sizeof cmd, "'%s' mesh info '%s' --json --density 2 2>&1", tlbf_test_exe(), obj);
    assert_int_equal(tlbf_test_run(cmd, &out), 0);
    json_error_t je;
    json_t *j = json_loads(out, 0, &je);
    if (!j) print_message("%s\n", out);
    assert_non_null(j);
    assert_int_equal(json_integer_value(json_object_get(j, "triangles")), 12);
    assert_int_equal(json_integer_value(json_object_get(j, "vertices")), 8);
    assert_true(json_is_true(json_object_get(j, "closed")));
    assert_near_rel(json_real_value(json_object_get(j, "volume")), 6.0, 1e-14, 0.0);
    assert_near_rel(json_real_value(json_object_get(j, "area")), 22.0, 1e-14, 0.0);
    assert_near_rel(json_real_value(json_object_get(j, "mass")), 12.0, 1e-14, 0.0);
    for (int i = 0; i < 3; ++i) {
        assert_near(json_real_value(json_array_get(json_object_get(j, "centroid"), i)), c[i],
                    1e-14);
        assert_near(json_real_value(json_array_get(json_object_get(j, "bbox_min"), i)), c[i] - h[i],
                    1e-15);
        assert_near(json_real_value(json_array_get(json_object_get(j, "bbox_max"), i)), c[i] + h[i],
                    1e-15);
    }
    /* Izz of a 1 x 2 x 3 box of mass 12: 12/12 (1 + 4) */
    assert_near_rel(json_real_value(json_array_get(json_object_get(j, "inertia"), 2)), 5.0, 1e-13,
                    0.0);
    json_decref(j);
    free(out);
    /* open: the last face left out */
    write_file(obj, text, (size_t)closed_len);
    n = closed_len;
    for (int t = 0; t < 10; ++t)
        n += snprintf(text + n, sizeof text - (size_t)n, "f %d %d %d\n", b.m.triangles[3 * t] + 1,
                      b.m.triangles[3 * t + 1] + 1, b.m.triangles[3 * t + 2] + 1);
    write_file(obj, text, (size_t)n);
    snprintf(cmd, sizeof cmd, "'%s' mesh info '%s' --json 2>&1", tlbf_test_exe(), obj);
    assert_int_equal(tlbf_test_run(cmd, &out), 0);
    j = json_loads(out, 0, &je);
    assert_non_null(j);
    assert_true(json_is_null(json_object_get(j, "volume")));
    assert_true(json_is_real(json_object_get(j, "volume_estimate")));
    assert_int_equal(json_integer_value(json_object_get(j, "boundary_edges")), 4);
    json_decref(j);
    free(out);
    snprintf(cmd, sizeof cmd, "'%s' mesh info '%s' --density 1000 2>&1", tlbf_test_exe(), obj);
    assert_int_equal(tlbf_test_run(cmd, &out), 1);
    assert_non_null(strstr(out,
                           "cli_box.obj: mesh: mass properties need a closed, consistently "
                           "oriented surface; this one has 4 boundary"));
    free(out);
    snprintf(cmd, sizeof cmd, "'%s' mesh info '%s' --density -1 2>&1", tlbf_test_exe(), obj);
    assert_int_equal(tlbf_test_run(cmd, &out), 2);
    assert_non_null(strstr(out, "--density must be positive, not '-1'"));
    free(out);
    tlbf_mesh_free(&b.m);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_box),
        cmocka_unit_test(test_sphere_converges),
        cmocka_unit_test(test_torus),
        cmocka_unit_test(test_hollow_and_signed_solids),
        cmocka_unit_test(test_topology_defects),
        cmocka_unit_test(test_assimp_text_formats),
        cmocka_unit_test(test_vtp_layouts),
        cmocka_unit_test(test_vtp_errors),
        cmocka_unit_test(test_bad_files),
        cmocka_unit_test(test_cli_info),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_humerus_vtp_and_stl),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, NULL, NULL);
}
