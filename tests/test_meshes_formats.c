/* test_meshes_formats.c - every format tlbf reads through assimp: a closed
 * mesh written by assimp's own exporter (STL ascii and binary, OBJ, PLY
 * ascii and binary, glTF 2.0 text and binary, Collada, 3MF) reads back with
 * the same triangles, bit for bit (coordinates on a 1/8 grid, exact in
 * float32 and in short decimals); each file and a hand-written OFF
 * truncated and corrupted gives a message naming it, or a mesh that
 * measures, and never a crash; NaN coordinates are refused with the vertex
 * named. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_mesh.h"
#include "tlbf_test_util.h"

#include <assimp/cexport.h>
#include <assimp/cimport.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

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

static unsigned char *slurp(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *b = malloc((size_t)len + 1);
    assert_non_null(b);
    assert_int_equal(fread(b, 1, (size_t)len, f), (size_t)len);
    fclose(f);
    *n = (size_t)len;
    return b;
}

/* A UV sphere of radius 4 (6 rings, 12 segments) with its vertices on the
 * 1/8 grid, as OBJ text: closed and outward. */
static void write_grid_sphere_obj(const char *path)
{
    const int n = 6, seg = 12;
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "v 0 0 4\n");
    for (int i = 1; i < n; ++i)
        for (int j = 0; j < seg; ++j) {
            const double th = PI * i / n, ph = 2 * PI * j / seg;
            fprintf(f, "v %.3f %.3f %.3f\n", round(32 * sin(th) * cos(ph)) / 8,
                    round(32 * sin(th) * sin(ph)) / 8, round(32 * cos(th)) / 8);
        }
    fprintf(f, "v 0 0 -4\n");
    const int bottom = 1 + (n - 1) * seg;
#define RING(i, j) (2 + ((i)-1) * seg + ((j) % seg))
    for (int j = 0; j < seg; ++j) {
        fprintf(f, "f 1 %d %d\n", RING(1, j), RING(1, j + 1));
        fprintf(f, "f %d %d %d\n", bottom + 1, RING(n - 1, j + 1), RING(n - 1, j));
    }
    for (int i = 1; i < n - 1; ++i)
        for (int j = 0; j < seg; ++j) {
            fprintf(f, "f %d %d %d\n", RING(i, j), RING(i + 1, j), RING(i + 1, j + 1));
            fprintf(f, "f %d %d %d\n", RING(i, j), RING(i + 1, j + 1), RING(i, j + 1));
        }
#undef RING
    fclose(f);
}

/* A triangle as its three corners, turned so the smallest comes first
 * (the orientation kept). */
typedef struct tri9 {
    double c[9];
} tri9;

static int corner_cmp(const double *a, const double *b)
{
    for (int i = 0; i < 3; ++i)
        if (a[i] != b[i]) return a[i] < b[i] ? -1 : 1;
    return 0;
}

static int tri_cmp(const void *a, const void *b)
{
    const tri9 *x = a, *y = b;
    for (int i = 0; i < 9; ++i)
        if (x->c[i] != y->c[i]) return x->c[i] < y->c[i] ? -1 : 1;
    return 0;
}

static tri9 *canonical(const tlbf_mesh *m)
{
    tri9 *t = malloc((size_t)m->n_triangles * sizeof *t);
    assert_non_null(t);
    for (int k = 0; k < m->n_triangles; ++k) {
        const double *p[3];
        for (int i = 0; i < 3; ++i)
            p[i] = m->vertices + 3 * m->triangles[3 * k + i];
        int first = 0;
        for (int i = 1; i < 3; ++i)
            if (corner_cmp(p[i], p[first]) < 0) first = i;
        for (int i = 0; i < 3; ++i)
            memcpy(t[k].c + 3 * i, p[(first + i) % 3], 3 * sizeof(double));
    }
    qsort(t, (size_t)m->n_triangles, sizeof *t, tri_cmp);
    return t;
}

static void read_ok(const char *path, tlbf_mesh *m)
{
    tlbf_error err = {0};
    int rc = tlbf_mesh_read(path, m, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
}

static const struct {
    const char *id, *ext;
} exported[] = {{"stl", "stl"},  {"stlb", "stl"},    {"objnomtl", "obj"},
                {"ply", "ply"},  {"plyb", "ply"},    {"gltf2", "gltf"},
                {"glb2", "glb"}, {"collada", "dae"}, {"3mf", "3mf"}};
#define N_EXPORTED (sizeof exported / sizeof exported[0])

static const char *exported_path(size_t k)
{
    static char name[64];
    snprintf(name, sizeof name, "exported_%s.%s", exported[k].id, exported[k].ext);
    return tmp_path(name);
}

/* Write the sphere with assimp's exporter in format k. */
static void export_sphere(size_t k)
{
    const char *obj = tmp_path("grid_sphere.obj");
    write_grid_sphere_obj(obj);
    const struct aiScene *scene = aiImportFile(obj, aiProcess_Triangulate);
    assert_non_null(scene);
    const int rc = aiExportScene(scene, exported[k].id, exported_path(k), 0);
    if (rc != aiReturn_SUCCESS) print_message("%s: %s\n", exported[k].id, aiGetErrorString());
    assert_int_equal(rc, aiReturn_SUCCESS);
    aiReleaseImport(scene);
}

static void test_exporter_round_trip(void **state)
{
    (void)state;
    const char *obj = tmp_path("grid_sphere.obj");
    write_grid_sphere_obj(obj);
    tlbf_mesh ref;
    read_ok(obj, &ref);
    assert_int_equal(ref.n_triangles, 2 * 12 * 5);
    assert_int_equal(ref.n_vertices, 2 + 5 * 12);
    tri9 *a = canonical(&ref);
    tlbf_mesh_properties pr;
    tlbf_error err = {0};
    assert_int_equal(tlbf_mesh_measure(&ref, 0, &pr, &err), 0);
    assert_true(pr.oriented);
    for (size_t k = 0; k < N_EXPORTED; ++k) {
        export_sphere(k);
        tlbf_mesh m;
        read_ok(exported_path(k), &m);
        print_message("%-8s %d triangles, %d vertices\n", exported[k].id, m.n_triangles,
                      m.n_vertices);
        assert_int_equal(m.n_triangles, ref.n_triangles);
        assert_int_equal(m.n_vertices, ref.n_vertices);
        tri9 *b = canonical(&m);
        for (int t = 0; t < m.n_triangles; ++t)
            if (tri_cmp(&a[t], &b[t]))
                fail_msg("%s: triangle %d differs after the round trip (%.17g %.17g %.17g ...)",
                         exported[k].id, t, b[t].c[0], b[t].c[1], b[t].c[2]);
        tlbf_mesh_properties p;
        assert_int_equal(tlbf_mesh_measure(&m, 0, &p, &err), 0);
        assert_true(p.oriented);
        assert_near(p.volume, pr.volume, 0);
        free(b);
        tlbf_mesh_free(&m);
    }
    free(a);
    tlbf_mesh_free(&ref);
}

/* Reading a damaged file: an error whose message names the file, or a mesh
 * (text formats cut at a line end are valid shorter files) that measures
 * or is refused with a message. Returns 1 for an error. */
static int read_damaged(const char *path)
{
    tlbf_mesh m;
    tlbf_error err = {0};
    int rc = tlbf_mesh_read(path, &m, &err);
    if (rc) {
        assert_true(rc < 0);
        if (!strstr(err.message, path)) fail_msg("message without the file: %s", err.message);
        return 1;
    }
    tlbf_mesh_properties p;
    rc = tlbf_mesh_measure(&m, 0, &p, &err);
    if (rc) assert_true(strlen(err.message) > 0);
    tlbf_mesh_free(&m);
    return 0;
}

static const char off_text[] = "OFF\n8 12 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n"
                               "1 1 1\n3 0 2 3\n3 0 3 1\n3 4 5 7\n3 4 7 6\n3 0 1 5\n3 0 5 4\n"
                               "3 2 6 7\n3 2 7 3\n3 0 4 6\n3 0 6 2\n3 1 3 7\n3 1 7 5\n";

/* Every format cut to 0, 10%, 50%, 90% of its bytes, and with bytes in the
 * middle overwritten: no crash, and an error naming the file, except where
 * the damaged file is a valid one (an OBJ cut at a line end, a binary STL
 * with other floats). */
static void test_truncated_and_corrupt(void **state)
{
    (void)state;
    write_file(tmp_path("box.off"), off_text, sizeof off_text - 1);
    for (size_t k = 0; k <= N_EXPORTED; ++k) {
        const char *src = k < N_EXPORTED ? exported_path(k) : tmp_path("box.off");
        const char *ext = k < N_EXPORTED ? exported[k].ext : "off";
        if (k < N_EXPORTED) export_sphere(k);
        size_t n;
        unsigned char *data = slurp(src, &n);
        static const double cuts[] = {0.0, 0.1, 0.5, 0.9};
        for (size_t c = 0; c < 4; ++c) {
            char name[64];
            snprintf(name, sizeof name, "cut%zu_%zu.%s", k, c, ext);
            const char *p = tmp_path(name);
            write_file(p, data, (size_t)(cuts[c] * (double)n));
            const int failed = read_damaged(p);
            /* only OBJ has no count or end marker: cut at a line end it is a
             * shorter file */
            if (strcmp(ext, "obj") || c <= 1) assert_true(failed);
        }
        /* corrupt: bytes from a quarter to three quarters replaced */
        unsigned char *bad = malloc(n + 1);
        assert_non_null(bad);
        memcpy(bad, data, n);
        for (size_t i = n / 4; i < 3 * n / 4; ++i)
            bad[i] = (unsigned char)(0x9b ^ (i * 131));
        char name[64];
        snprintf(name, sizeof name, "corrupt%zu.%s", k, ext);
        write_file(tmp_path(name), bad, n);
        /* binary STL is raw floats: garbage in them is still an STL */
        const int failed = read_damaged(tmp_path(name));
        if (k == N_EXPORTED || strcmp(exported[k].id, "stlb")) assert_true(failed);
        free(bad);
        free(data);
    }
}

/* Binary STL keeps NaN exactly: refused, naming the file and vertex. */
static void test_nan_coordinates(void **state)
{
    (void)state;
    unsigned char buf[84 + 50];
    memset(buf, 0, sizeof buf);
    const uint32_t one = 1;
    memcpy(buf + 80, &one, 4);
    const float v[12] = {0, 0, 1, 0, 0, 0, 1, 0, 0, NAN, 1, 0};
    memcpy(buf + 84, v, sizeof v);
    const char *p = tmp_path("nan.stl");
    write_file(p, buf, sizeof buf);
    tlbf_mesh m;
    tlbf_error err = {0};
    assert_int_equal(tlbf_mesh_read(p, &m, &err), TLBF_ENUMERIC);
    char expected[4200];
    snprintf(expected, sizeof expected, "%s: vertex 2 has a NaN or infinite coordinate", p);
    assert_string_equal(err.message, expected);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exporter_round_trip),
        cmocka_unit_test(test_truncated_and_corrupt),
        cmocka_unit_test(test_nan_coordinates),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
