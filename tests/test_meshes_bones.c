/* test_meshes_bones.c - a model's bone meshes (core/bones/tlbf_bones.h):
 * OpenSim's search order (model folder, its Geometry/, then the given
 * folders), twins, the notes for meshes not found, vertices placed in the
 * body frame with scale and offset (against a rotation built here from its
 * definition), and the inertia check against a box's closed form. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_bones.h"
#include "tlbf_test_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const char *tmp_path(const char *name)
{
    static char path[8][4096];
    static int k;
    k = (k + 1) % 8;
    snprintf(path[k], sizeof path[k], "%s/%s", tlbf_test_tmpdir(), name);
    return path[k];
}

/* A box [0,a] x [0,b] x [0,c] as OBJ (outward quads). */
static void write_box_obj(const char *path, double a, double b, double c)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    for (int v = 0; v < 8; ++v)
        fprintf(f, "v %.17g %.17g %.17g\n", (v & 1) ? a : 0.0, (v & 2) ? b : 0.0,
                (v & 4) ? c : 0.0);
    fprintf(f, "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n");
    fclose(f);
}

/* A model with one body "bone" and one mesh naming `file`, read from
 * `source` (its folder is where the search starts). */
static void one_mesh_model(tlbf_model_desc *d, const char *source, const char *file)
{
    tlbf_error err = {0};
    assert_int_equal(tlbf_model_desc_init(d, "m", &err), 0);
    int b = tlbf_model_add_body(d, "bone", &err);
    assert_int_equal(b, 1);
    d->bodies[b].mass = 1;
    assert_int_equal(tlbf_model_add_mesh(d, file, b, &err), 0);
    free(d->source);
    d->source = strdup(source);
}

static void find(const tlbf_model_desc *d, const char *file, const char *const *dirs, int n,
                 const char *expected, int expected_twin)
{
    char *found = NULL;
    int twin = -1;
    tlbf_error err = {0};
    assert_int_equal(tlbf_bones_find_file(d, file, dirs, n, &found, &twin, &err), 0);
    if (!expected) {
        assert_null(found);
        return;
    }
    assert_non_null(found);
    assert_string_equal(found, expected);
    assert_int_equal(twin, expected_twin);
    free(found);
}

static void test_search_order(void **state)
{
    (void)state;
    char model_dir[2048], geo[4096], extra[2048], model[4096];
    snprintf(model_dir, sizeof model_dir, "%s", tmp_path("search"));
    snprintf(geo, sizeof geo, "%s/Geometry", model_dir);
    snprintf(extra, sizeof extra, "%s", tmp_path("search_extra"));
    snprintf(model, sizeof model, "%s/model.osim", model_dir);
    assert_int_equal(mkdir(model_dir, 0777), 0);
    assert_int_equal(mkdir(geo, 0777), 0);
    assert_int_equal(mkdir(extra, 0777), 0);
    char in_model[4200], in_geo[4200], in_extra[4200], twin[4200];
    snprintf(in_model, sizeof in_model, "%s/b.obj", model_dir);
    snprintf(in_geo, sizeof in_geo, "%s/b.obj", geo);
    snprintf(in_extra, sizeof in_extra, "%s/b.obj", extra);
    snprintf(twin, sizeof twin, "%s/t.stl", extra);
    write_box_obj(in_model, 1, 1, 1);
    write_box_obj(in_geo, 1, 1, 1);
    write_box_obj(in_extra, 1, 1, 1);
    write_box_obj(twin, 1, 1, 1); /* an OBJ body under .stl: only its name matters here */
    tlbf_model_desc d;
    one_mesh_model(&d, model, "b.obj");
    const char *dirs[] = {extra};
    find(&d, "b.obj", dirs, 1, in_model, 0);
    unlink(in_model);
    find(&d, "b.obj", dirs, 1, in_geo, 0);
    unlink(in_geo);
    find(&d, "b.obj", dirs, 1, in_extra, 0);
    find(&d, "b.obj", NULL, 0, NULL, 0);
    find(&d, "t.vtp", dirs, 1, twin, 1);
    find(&d, in_extra, NULL, 0, in_extra, 0); /* absolute: as it is */
    tlbf_model_desc_free(&d);
}

/* A mesh not found is a note naming the mesh, its body and the folders. */
static void test_not_found_note(void **state)
{
    (void)state;
    char model[4200];
    snprintf(model, sizeof model, "%s/nowhere.osim", tlbf_test_tmpdir());
    tlbf_model_desc d;
    one_mesh_model(&d, model, "femur.vtp");
    tlbf_bones bones;
    tlbf_notes notes = {0};
    tlbf_error err = {0};
    const char *dirs[] = {"/no/such/dir"};
    assert_int_equal(tlbf_bones_load(&d, dirs, 1, &bones, &notes, &err), 0);
    assert_int_equal(bones.n, 1);
    assert_int_equal(bones.n_found, 0);
    assert_null(bones.bones[0].path);
    assert_int_equal(bones.bones[0].mesh.n_vertices, 0);
    assert_int_equal(notes.count, 1);
    char expected[8192];
    snprintf(expected, sizeof expected,
             "%s: mesh 'femur.vtp' of body 'bone' not found (looked in %s, %s/Geometry, "
             "/no/such/dir)",
             model, tlbf_test_tmpdir(), tlbf_test_tmpdir());
    assert_string_equal(notes.lines[0], expected);
    tlbf_notes_free(&notes);
    tlbf_bones_free(&bones);
    tlbf_model_desc_free(&d);
}

/* Body-fixed X-Y-Z: R = Rx(a) Ry(b) Rz(c), written out here. */
static void rotation_xyz(const double q[3], double R[3][3])
{
    const double ca = cos(q[0]), sa = sin(q[0]), cb = cos(q[1]), sb = sin(q[1]), cc = cos(q[2]),
                 sc = sin(q[2]);
    const double X[3][3] = {{1, 0, 0}, {0, ca, -sa}, {0, sa, ca}};
    const double Y[3][3] = {{cb, 0, sb}, {0, 1, 0}, {-sb, 0, cb}};
    const double Z[3][3] = {{cc, -sc, 0}, {sc, cc, 0}, {0, 0, 1}};
    double XY[3][3];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            XY[i][j] = 0;
            for (int k = 0; k < 3; ++k)
                XY[i][j] += X[i][k] * Y[k][j];
        }
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            R[i][j] = 0;
            for (int k = 0; k < 3; ++k)
                R[i][j] += XY[i][k] * Z[k][j];
        }
}

/* Vertices in the body frame: R (scale .* v) + t; and the inertia check of
 * a scaled box against its closed form at the default bone density. */
static void test_placement_and_inertia(void **state)
{
    (void)state;
    char model[4200];
    snprintf(model, sizeof model, "%s/placed.osim", tlbf_test_tmpdir());
    write_box_obj(tmp_path("box.obj"), 1, 1, 1);
    tlbf_model_desc d;
    one_mesh_model(&d, model, "box.obj");
    tlbf_mesh_desc *md = &d.meshes[0];
    const double s[3] = {0.02, 0.03, 0.3}, q[3] = {0.3, -0.7, 1.1}, t[3] = {0.1, -0.2, 0.05};
    memcpy(md->scale, s, sizeof s);
    memcpy(md->offset.rotation_xyz, q, sizeof q);
    memcpy(md->offset.translation, t, sizeof t);
    tlbf_bones bones;
    tlbf_error err = {0};
    int rc = tlbf_bones_load(&d, NULL, 0, &bones, NULL, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    assert_int_equal(bones.n_found, 1);
    const tlbf_mesh *m = &bones.bones[0].mesh;
    assert_int_equal(m->n_vertices, 8);
    double R[3][3];
    rotation_xyz(q, R);
    /* vertex 7 of the file is (1, 1, 1) */
    int corner = -1;
    for (int v = 0; v < 8; ++v) {
        double expect[3];
        for (int i = 0; i < 3; ++i)
            expect[i] = R[i][0] * s[0] + R[i][1] * s[1] + R[i][2] * s[2] + t[i];
        double d2 = 0;
        for (int i = 0; i < 3; ++i)
            d2 += pow(m->vertices[3 * v + i] - expect[i], 2);
        if (d2 < 1e-24) corner = v;
    }
    assert_true(corner >= 0);
    /* the body's own values: the box's closed form, so every ratio is 1 */
    const double rho = TLBF_BONE_DENSITY, mass = rho * s[0] * s[1] * s[2];
    tlbf_body_desc *body = &d.bodies[1];
    body->mass = mass;
    double c_local[3] = {s[0] / 2, s[1] / 2, s[2] / 2};
    for (int i = 0; i < 3; ++i)
        body->mass_center[i] =
            R[i][0] * c_local[0] + R[i][1] * c_local[1] + R[i][2] * c_local[2] + t[i];
    const double J[3] = {mass / 12 * (s[1] * s[1] + s[2] * s[2]),
                         mass / 12 * (s[0] * s[0] + s[2] * s[2]),
                         mass / 12 * (s[0] * s[0] + s[1] * s[1])};
    double I[3][3]; /* R diag(J) R^T, the tensor; OpenSim's products are its entries */
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            I[i][j] =
                R[i][0] * J[0] * R[j][0] + R[i][1] * J[1] * R[j][1] + R[i][2] * J[2] * R[j][2];
    const double expect6[6] = {I[0][0], I[1][1], I[2][2], I[0][1], I[0][2], I[1][2]};
    memcpy(body->inertia, expect6, sizeof expect6);
    tlbf_bone_check *checks = NULL;
    int n = 0;
    rc = tlbf_bones_check_inertia(&d, &bones, 0.0, &checks, &n, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    assert_int_equal(n, 1);
    assert_int_equal(checks[0].body, 1);
    assert_int_equal(checks[0].estimate, 0);
    assert_near_rel(checks[0].mesh_volume, s[0] * s[1] * s[2], 1e-12, 0);
    assert_near(checks[0].mass_ratio, 1.0, 1e-12);
    for (int i = 0; i < 3; ++i)
        assert_near(checks[0].inertia_ratio[i], 1.0, 1e-10);
    for (int k = 0; k < 6; ++k)
        assert_near(checks[0].mesh_inertia[k], expect6[k], 1e-12 * J[0]);
    assert_near(checks[0].mass_center_distance, 0.0, 1e-14);
    free(checks);
    tlbf_bones_free(&bones);
    tlbf_model_desc_free(&d);
}

/* A file found but unreadable is an error naming the mesh, its body and
 * the file; a single flat triangle encloses no volume for the check. */
static void test_unreadable_mesh(void **state)
{
    (void)state;
    const char *bad = tmp_path("bad.stl");
    FILE *f = fopen(bad, "w");
    assert_non_null(f);
    fputs("not an stl", f);
    fclose(f);
    char model[4200];
    snprintf(model, sizeof model, "%s/bad.osim", tlbf_test_tmpdir());
    tlbf_model_desc d;
    one_mesh_model(&d, model, "bad.stl");
    tlbf_bones bones;
    tlbf_error err = {0};
    assert_int_equal(tlbf_bones_load(&d, NULL, 0, &bones, NULL, &err), TLBF_EPARSE);
    char expected[8192];
    snprintf(expected, sizeof expected,
             "mesh 'bad.stl' of body 'bone': %s/bad.stl: not a mesh assimp can read",
             tlbf_test_tmpdir());
    assert_non_null(strstr(err.message, expected));
    tlbf_bones_free(&bones);
    tlbf_model_desc_free(&d);

    f = fopen(tmp_path("flat.obj"), "w");
    assert_non_null(f);
    fputs("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", f);
    fclose(f);
    one_mesh_model(&d, model, "flat.obj");
    assert_int_equal(tlbf_bones_load(&d, NULL, 0, &bones, NULL, &err), 0);
    tlbf_bone_check *c = NULL;
    int n = 0;
    assert_int_equal(tlbf_bones_check_inertia(&d, &bones, 0, &c, &n, &err), TLBF_ENUMERIC);
    snprintf(expected, sizeof expected, "%s/flat.obj: mesh: the surface encloses no volume",
             tlbf_test_tmpdir());
    assert_string_equal(err.message, expected);
    assert_null(c);
    tlbf_bones_free(&bones);
    tlbf_model_desc_free(&d);
}

/* arm26 finds all its meshes in its Geometry/ folder. */
static void test_arm26_bones(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(path, "arm26/arm26.osim");
    tlbf_model_desc d;
    tlbf_notes notes = {0};
    tlbf_error err = {0};
    int rc = tlbf_model_read(path, NULL, NULL, &d, &notes, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    tlbf_notes_free(&notes);
    tlbf_bones bones;
    rc = tlbf_bones_load(&d, NULL, 0, &bones, &notes, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    assert_true(bones.n > 20);
    assert_int_equal(bones.n_found, bones.n);
    assert_int_equal(notes.count, 0);
    int humerus = tlbf_model_find_body(&d, "r_humerus");
    int found = 0;
    for (int k = 0; k < bones.n; ++k)
        if (bones.bones[k].body == humerus && strstr(bones.bones[k].path, "arm_r_humerus.vtp")) {
            found = 1;
            assert_int_equal(bones.bones[k].mesh.n_triangles, 588);
        }
    assert_true(found);
    tlbf_notes_free(&notes);
    tlbf_bones_free(&bones);
    tlbf_model_desc_free(&d);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_search_order),
        cmocka_unit_test(test_not_found_note),
        cmocka_unit_test(test_placement_and_inertia),
        cmocka_unit_test(test_unreadable_mesh),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_arm26_bones),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, NULL, NULL);
}
