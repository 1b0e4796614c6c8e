/* test_meshes_cli.c - `tlbf mesh check`, `mesh fit`, `mesh attach` and
 * `momentarms --fit-wraps` end to end: a box bone whose body carries the
 * box's own closed-form inertia (every ratio 1), a path point inside it
 * (winding number 1) and one outside, an attachment snapped onto the box's
 * top face (closed form), a sphere fitted to a generated noisy sphere, the
 * errors a researcher meets (too few points, a landmark not there, a body
 * without a mesh), and with the reference data the worked example of
 * docs/meshes.md on Holzbaur's humerus. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"

#include <jansson.h>
#include <math.h>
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

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

/* The box [0,a] x [0,b] x [0,c] as OBJ, outward. */
static void write_box(const char *path, double a, double b, double c)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    for (int v = 0; v < 8; ++v)
        fprintf(f, "v %.17g %.17g %.17g\n", (v & 1) ? a : 0.0, (v & 2) ? b : 0.0,
                (v & 4) ? c : 0.0);
    fprintf(f, "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n");
    fclose(f);
}

/* A model whose body "bone" is the box 0.0625 x 0.03125 x 0.25 m at bone
 * density 1850 (mass centre at its middle, inertia m/12 (b^2 + c^2) ...),
 * with the box mesh and a muscle from inside the box to the ground. */
static const char *write_box_model(void)
{
    /* sizes exact in float32, as assimp reads OBJ */
    write_box(tmp_path("box.obj"), 0.0625, 0.03125, 0.25);
    const double a = 0.0625, b = 0.03125, c = 0.25, m = 1850 * a * b * c;
    char text[4096];
    snprintf(text, sizeof text,
             "{\"format\": \"tlbf-model-1\", \"name\": \"boxbone\",\n"
             " \"bodies\": [{\"name\": \"bone\", \"mass\": %.17g, \"mass_center\": [%.17g, "
             "%.17g, %.17g],\n"
             "   \"inertia\": [%.17g, %.17g, %.17g, 0, 0, 0]}],\n"
             " \"coordinates\": [{\"name\": \"q\", \"range\": [-1, 1]}],\n"
             " \"joints\": [{\"name\": \"j\", \"type\": \"pin\", \"parent\": \"ground\", "
             "\"child\": \"bone\", \"coordinates\": [\"q\"]}],\n"
             " \"muscles\": [{\"name\": \"M\", \"class\": \"PathActuator\", "
             "\"max_isometric_force\": 100,\n"
             "   \"path_points\": [{\"name\": \"in_bone\", \"body\": \"bone\", \"location\": "
             "[0.02, 0.015, 0.1]},\n"
             "                     {\"name\": \"out\", \"body\": \"bone\", \"location\": [0.02, "
             "0.015, 0.35]},\n"
             "                     {\"name\": \"far\", \"body\": \"ground\", \"location\": [1, 0, "
             "0]}]}],\n"
             " \"meshes\": [{\"file\": \"box.obj\", \"body\": \"bone\"}]}\n",
             m, a / 2, b / 2, c / 2, m / 12 * (b * b + c * c), m / 12 * (a * a + c * c),
             m / 12 * (a * a + b * b));
    const char *path = tmp_path("boxbone.json");
    write_text(path, text);
    return path;
}

static json_t *run_json(const char *args, int expect)
{
    char *out = NULL, *err = NULL;
    const int rc = tlbf_test_run_tlbf(args, &out, &err);
    if (rc != expect) print_message("tlbf %s\n%s\n%s\n", args, out, err);
    assert_int_equal(rc, expect);
    json_error_t je;
    json_t *j = json_loads(out, 0, &je);
    if (!j) print_message("%s\n", out);
    assert_non_null(j);
    free(out);
    free(err);
    return j;
}

static void test_check_box(void **state)
{
    (void)state;
    const char *model = write_box_model();
    char args[4200];
    snprintf(args, sizeof args, "mesh check '%s' --json", model);
    json_t *j = run_json(args, 0);
    assert_near(json_real_value(json_object_get(j, "density")), 1850, 0);
    assert_string_equal(json_string_value(json_object_get(j, "density_source")),
                        "cortical bone, ICRP (NIST material composition data)");
    json_t *b = json_array_get(json_object_get(j, "bodies"), 0);
    assert_string_equal(json_string_value(json_object_get(b, "body")), "bone");
    assert_false(json_is_true(json_object_get(b, "estimate")));
    assert_near(json_real_value(json_object_get(b, "mass_ratio")), 1.0, 1e-12);
    for (int i = 0; i < 3; ++i)
        assert_near(json_real_value(json_array_get(json_object_get(b, "inertia_ratio"), i)), 1.0,
                    1e-10);
    assert_near(json_real_value(json_object_get(b, "mass_center_distance")), 0.0, 1e-15);
    /* two points on the bone; the one at z = 0.1 is inside, 0.015 m from the
     * nearest face (y = 0, y = 0.03125 is 0.01625 away) */
    assert_int_equal(json_integer_value(json_object_get(j, "path_points_checked")), 2);
    json_t *in = json_object_get(j, "path_points_inside");
    assert_int_equal(json_array_size(in), 1);
    json_t *p = json_array_get(in, 0);
    assert_string_equal(json_string_value(json_object_get(p, "point")), "in_bone");
    assert_near(json_real_value(json_object_get(p, "winding")), 1.0, 1e-12);
    assert_near(json_real_value(json_object_get(p, "depth")), 0.015, 1e-15);
    json_decref(j);
}

/* An attachment given 0.02 m above the top face lands on it; one named by a
 * landmark too; the written model carries both. */
static void test_attach_box(void **state)
{
    (void)state;
    const char *model = write_box_model();
    const char *att = tmp_path("attach.json");
    write_text(att,
               "{\"landmarks\": [{\"name\": \"side\", \"location\": [0.0725, 0.01, 0.2]}],\n"
               " \"attachments\": [\n"
               "  {\"muscle\": \"M\", \"point\": \"origin\", \"location\": [0.01, 0.02, 0.27]},\n"
               "  {\"muscle\": \"M\", \"point\": \"out\", \"landmark\": \"side\"}]}\n");
    const char *out = tmp_path("attached.json");
    char args[8400], *o = NULL, *e = NULL;
    snprintf(args, sizeof args, "mesh attach '%s' --attachments '%s' --out '%s'", model, att, out);
    int rc = tlbf_test_run_tlbf(args, &o, &e);
    if (rc) print_message("%s\n%s\n", o, e);
    assert_int_equal(rc, 0);
    assert_non_null(strstr(o, "M point 1 'in_bone' on bone: moved 0.02 m to 0.01 0.02 0.25"));
    assert_non_null(strstr(o, "M point 2 'out' on bone: moved 0.01 m to 0.0625 0.01 0.2"));
    assert_non_null(strstr(o, "2 attachments placed; 0 of 2 path points on bones lie inside one"));
    free(o);
    free(e);
    json_error_t je;
    json_t *m = json_load_file(out, 0, &je);
    assert_non_null(m);
    json_t *pts = json_object_get(json_array_get(json_object_get(m, "muscles"), 0), "path_points");
    json_t *loc = json_object_get(json_array_get(pts, 0), "location");
    assert_near(json_real_value(json_array_get(loc, 2)), 0.25, 1e-15);
    loc = json_object_get(json_array_get(pts, 1), "location");
    assert_near(json_real_value(json_array_get(loc, 0)), 0.0625, 1e-15);
    json_decref(m);
    /* errors: a landmark not there, a body without a mesh */
    write_text(att,
               "{\"attachments\": [{\"muscle\": \"M\", \"point\": \"origin\", "
               "\"landmark\": \"nowhere\"}]}");
    snprintf(args, sizeof args, "mesh attach '%s' --attachments '%s'", model, att);
    assert_int_equal(tlbf_test_run_tlbf(args, NULL, &e), 1);
    char expected[4300];
    snprintf(expected, sizeof expected,
             "tlbf: error: %s: attachments[0]: no landmark 'nowhere' in the file's "
             "\"landmarks\"",
             att);
    assert_non_null(strstr(e, expected));
    free(e);
    write_text(att,
               "{\"attachments\": [{\"muscle\": \"M\", \"point\": \"insertion\", "
               "\"location\": [0, 0, 0]}]}");
    assert_int_equal(tlbf_test_run_tlbf(args, NULL, &e), 1);
    assert_non_null(strstr(e,
                           "attachments[0] (M insertion): body 'ground' has no mesh found to "
                           "snap to"));
    free(e);
}

/* A noisy sphere (radius 0.024, 0.1 mm noise) as OBJ: the fit finds it;
 * a region with too few points is an error naming the region. */
static void test_fit_cli(void **state)
{
    (void)state;
    const char *obj = tmp_path("noisy_sphere.obj");
    FILE *f = fopen(obj, "w");
    assert_non_null(f);
    const int n = 16, seg = 32;
    unsigned seed = 12345;
    for (int i = 1; i < n; ++i)
        for (int j = 0; j < seg; ++j) {
            const double th = PI * i / n, ph = 2 * PI * j / seg;
            seed = seed * 1103515245u + 12345u;
            const double r = 0.024 + 1e-4 * (((seed >> 8) & 0xffff) / 32768.0 - 1.0);
            fprintf(f, "v %.17g %.17g %.17g\n", 0.01 + r * sin(th) * cos(ph),
                    -0.02 + r * sin(th) * sin(ph), 0.005 + r * cos(th));
        }
    for (int i = 0; i < n - 2; ++i)
        for (int j = 0; j < seg; ++j) {
            const int a = 1 + i * seg + j, b = 1 + i * seg + (j + 1) % seg;
            fprintf(f, "f %d %d %d\nf %d %d %d\n", a, a + seg, b + seg, a, b + seg, b);
        }
    fclose(f);
    char args[8400];
    const char *wraps = tmp_path("fitted.json");
    snprintf(args, sizeof args,
             "mesh fit '%s' --shape sphere --region ball:0.01,-0.02,0.03,0.02 --body humerus "
             "--name HEAD --json --out '%s'",
             obj, wraps);
    json_t *j = run_json(args, 0);
    json_t *w = json_array_get(json_object_get(j, "wrap_objects"), 0);
    assert_string_equal(json_string_value(json_object_get(w, "name")), "HEAD");
    assert_string_equal(json_string_value(json_object_get(w, "type")), "sphere");
    assert_string_equal(json_string_value(json_object_get(w, "body")), "humerus");
    /* uniform noise of half-width 0.1 mm: the radius within it */
    assert_near(json_real_value(json_object_get(w, "radius")), 0.024, 1e-4);
    const double c[3] = {0.01, -0.02, 0.005};
    for (int i = 0; i < 3; ++i)
        assert_near(json_real_value(json_array_get(json_object_get(w, "translation"), i)), c[i],
                    1e-4);
    json_t *fit = json_object_get(j, "fit");
    assert_true(json_real_value(json_object_get(fit, "rms")) < 1e-4);
    const double radius = json_real_value(json_object_get(w, "radius"));
    json_decref(j);
    /* the file for --fit-wraps holds the same object */
    json_error_t je;
    json_t *file = json_load_file(wraps, 0, &je);
    assert_non_null(file);
    assert_near(json_real_value(json_object_get(
                    json_array_get(json_object_get(file, "wrap_objects"), 0), "radius")),
                radius, 0);
    json_decref(file);
    char *e = NULL;
    snprintf(args, sizeof args,
             "mesh fit '%s' --shape ellipsoid --region ball:0.01468,-0.02,0.02854,0.0004", obj);
    assert_int_equal(tlbf_test_run_tlbf(args, NULL, &e), 1);
    char expected[8400];
    snprintf(expected, sizeof expected,
             "tlbf: error: %s: region 'ball:0.01468,-0.02,0.02854,0.0004': fit: the region holds 1 "
             "point; an ellipsoid fit needs at least 18",
             obj);
    assert_non_null(strstr(e, expected));
    free(e);
    snprintf(args, sizeof args, "mesh fit '%s' --shape cone --region all", obj);
    assert_int_equal(tlbf_test_run_tlbf(args, NULL, &e), 2);
    assert_non_null(strstr(e, "--shape must be sphere, cylinder, ellipsoid or torus, not 'cone'"));
    free(e);
}

/* --fit-wraps with a copy of the model's own wrap object changes nothing,
 * exactly; one that replaces nothing is an error naming it. */
static void test_fit_wraps_identity(void **state)
{
    (void)state;
    const char *w = tmp_path("same_elbow.json");
    write_text(w,
               "{\"wrap_objects\": [{\"name\": \"elbow_cylinder\", \"type\": \"cylinder\", "
               "\"body\": \"upper_arm\", \"translation\": [0, -0.2904, 0], \"radius\": 0.016, "
               "\"length\": 0.05}]}");
    char args[8400], *o = NULL, *e = NULL;
    snprintf(args, sizeof args,
             "momentarms '%s' --coord elbow_flexion --from 0 --to 120 --steps 12 --muscles "
             "biceps --fit-wraps '%s' --no-plot --out '%s'",
             tlbf_test_source("tests/data/models/arm2.json"), w, tmp_path("ma_same"));
    int rc = tlbf_test_run_tlbf(args, &o, &e);
    if (rc) print_message("%s\n%s\n", o, e);
    assert_int_equal(rc, 0);
    assert_non_null(strstr(o,
                           "biceps: moment arm with fitted wraps - with the model's: largest "
                           "+0.000 mm (at 0.00 deg), rms 0.000 mm"));
    free(o);
    free(e);
    write_text(w,
               "{\"wrap_objects\": [{\"name\": \"x\", \"replaces\": \"no_such\", \"type\": "
               "\"sphere\", \"body\": \"upper_arm\", \"radius\": 0.01}]}");
    rc = tlbf_test_run_tlbf(args, NULL, &e);
    assert_int_equal(rc, 1);
    char expected[4300];
    snprintf(expected, sizeof expected,
             "%s: wrap_objects[0] 'x': the model has no wrap object 'no_such' to replace", w);
    assert_non_null(strstr(e, expected));
    free(e);
}

/* docs/meshes.md's worked example: the humeral head of Holzbaur's humerus
 * as a sphere for SUPSP. */
static void test_worked_example(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(humerus, "holzbaur2005_upper_limb/geometry_stl_from_myo_sim/humerus.stl");
    const char *w = tmp_path("supsp.json");
    char args[8400];
    snprintf(args, sizeof args,
             "mesh fit '%s' --shape sphere --region ball:0,0,0,0.025 --body humerus --name SUPSP "
             "--json --out '%s'",
             humerus, w);
    json_t *j = run_json(args, 0);
    json_t *o = json_array_get(json_object_get(j, "wrap_objects"), 0);
    assert_near(json_real_value(json_object_get(o, "radius")), 0.02304, 1e-5);
    assert_int_equal(json_integer_value(json_object_get(json_object_get(j, "fit"), "points")), 68);
    json_decref(j);
    char *out = NULL, *e = NULL;
    snprintf(args, sizeof args,
             "momentarms '%s' --variant constrained --coord shoulder_elv --from 0 --to 120 "
             "--steps 60 --muscles SUPSP --fit-wraps '%s' --no-plot --out '%s'",
             tlbf_test_source("models/shoulder_desapio13.json"), w, tmp_path("ma_supsp"));
    int rc = tlbf_test_run_tlbf(args, &out, &e);
    if (rc) print_message("%s\n%s\n", out, e);
    assert_int_equal(rc, 0);
    assert_non_null(strstr(out,
                           "SUPSP constrained: moment arm with fitted wraps - with the "
                           "model's: largest -4.64"));
    free(out);
    free(e);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_check_box),
        cmocka_unit_test(test_attach_box),
        cmocka_unit_test(test_fit_cli),
        cmocka_unit_test(test_fit_wraps_identity),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_worked_example),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, NULL, NULL);
}
