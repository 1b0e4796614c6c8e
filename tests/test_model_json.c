/* test_model_json.c - the native JSON model format: reading (with variants),
 * exact round trips read -> write -> read, and bad input, each failure
 * asserting its code and message. References: the hand-written files in
 * tests/data/models (their numbers are checked here), bit-for-bit equality
 * of round trips, and OpenSim's arm26/upper_limb files through the .osim
 * reader when the reference data is present. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"
#include "tlbf_model.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *model_path(const char *name)
{
    static char buf[4][4096];
    static int k;
    char rel[512];
    snprintf(rel, sizeof rel, "tests/data/models/%s", name);
    char *p = buf[k++ % 4];
    snprintf(p, 4096, "%s", tlbf_test_source(rel));
    return p;
}

static void read_ok(const char *file, const char *variant, tlbf_model_desc *d)
{
    tlbf_error err;
    tlbf_error_clear(&err);
    int rc = tlbf_model_read_json(model_path(file), variant, d, &err);
    if (rc != 0) fail_msg("reading %s: %s", file, err.message);
}

/* read -> write (string and file) -> read gives an equal model, and writing
 * the re-read model gives the same text. */
static void check_round_trip(const tlbf_model_desc *a)
{
    tlbf_error err;
    char *text = NULL, *text2 = NULL;
    if (tlbf_model_write_json_string(a, &text, &err)) fail_msg("write: %s", err.message);
    tlbf_model_desc b, c;
    if (tlbf_model_read_json_string(text, "round_trip.json", NULL, &b, &err))
        fail_msg("re-read: %s\n%s", err.message, text);
    assert_true(tlbf_model_desc_equal(a, &b));
    assert_string_equal(b.source, "round_trip.json");
    assert_int_equal(tlbf_model_write_json_string(&b, &text2, &err), 0);
    assert_string_equal(text, text2);
    char path[4200];
    snprintf(path, sizeof path, "%s/round_trip_%s.json", tlbf_test_tmpdir(),
             a->name[0] ? "named" : "anon");
    assert_int_equal(tlbf_model_write_json(a, path, &err), 0);
    if (tlbf_model_read_json(path, NULL, &c, &err)) fail_msg("re-read file: %s", err.message);
    assert_true(tlbf_model_desc_equal(a, &c));
    free(text);
    free(text2);
    tlbf_model_desc_free(&b);
    tlbf_model_desc_free(&c);
}

static void test_arm2(void **state)
{
    (void)state;
    tlbf_model_desc d;
    tlbf_error err;
    read_ok("arm2.json", NULL, &d);
    assert_string_equal(d.name, "arm2");
    assert_int_equal(d.n_bodies, 3);
    assert_int_equal(d.n_joints, 2);
    assert_int_equal(d.n_coords, 2);
    assert_int_equal(d.n_muscles, 2);
    assert_int_equal(d.n_meshes, 2);
    assert_int_equal(d.n_metadata, 2);
    assert_string_equal(d.metadata_keys[1], "source");
    const int fore = tlbf_model_find_body(&d, "forearm");
    assert_int_equal(fore, 2);
    assert_true(d.bodies[fore].mass == 1.534315);
    assert_true(d.bodies[fore].inertia[2] == 0.020062);
    const int elbow = tlbf_model_find_joint(&d, "elbow");
    assert_int_equal(d.joints[elbow].type, TLBF_JOINT_PIN);
    assert_int_equal(d.joints[elbow].parent, 1);
    assert_int_equal(d.joints[elbow].child, 2);
    assert_true(d.joints[elbow].in_parent.translation[1] == -0.2904);
    const int q = tlbf_model_find_coordinate(&d, "elbow_flexion");
    assert_int_equal(d.coords[q].joint, elbow);
    assert_int_equal(d.joints[elbow].coords[0], q);
    assert_true(d.coords[q].range[1] == 2.2689 && d.coords[q].default_value == 0.5);
    assert_true(d.coords[q].clamped && !d.coords[q].locked);
    assert_int_equal(d.coords[q].motion, TLBF_MOTION_ROTATIONAL);
    const tlbf_muscle_desc *bic = &d.muscles[tlbf_model_find_muscle(&d, "biceps")];
    assert_string_equal(bic->class_name, "Thelen2003Muscle");
    assert_true(bic->max_isometric_force == 624.3 && bic->max_contraction_velocity == 10);
    assert_int_equal(bic->n_params, 2);
    assert_string_equal(bic->params[1].name, "activation_time_constant");
    assert_true(bic->params[1].value == 0.01);
    assert_int_equal(bic->n_points, 2);
    assert_int_equal(bic->points[1].body, fore);
    assert_int_equal(bic->n_wraps, 1);
    assert_int_equal(bic->wraps[0].range[0], -1);
    assert_string_equal(bic->wraps[0].method, "");
    assert_true(d.wrap_objects[0].length == 0.05);
    assert_string_equal(d.wrap_objects[0].quadrant, "all");
    assert_true(d.wrap_objects[0].active);
    assert_true(d.gravity[1] == -9.80665);
    /* physically valid for simulation, not only for kinematics */
    if (tlbf_model_desc_validate(&d, &err)) fail_msg("%s", err.message);
    assert_int_equal(tlbf_model_dof(&d), 2);
    check_round_trip(&d);
    tlbf_model_desc_free(&d);
}

static void test_rich_variants_round_trip(void **state)
{
    (void)state;
    tlbf_error err;
    char **names = NULL;
    int count = 0;
    assert_int_equal(tlbf_model_json_variants(model_path("rich.json"), &names, &count, &err), 0);
    assert_int_equal(count, 3);
    assert_string_equal(names[0], "full");
    assert_string_equal(names[1], "no_muscles");
    assert_string_equal(names[2], "zero_g");
    for (int i = 0; i < count; ++i)
        free(names[i]);
    free(names);
    assert_int_equal(tlbf_model_json_variants(model_path("arm2.json"), &names, &count, &err), 0);
    assert_int_equal(count, 0);
    assert_null(names);

    tlbf_model_desc d, full;
    read_ok("rich.json", NULL, &full); /* the default variant */
    read_ok("rich.json", "full", &d);
    assert_true(tlbf_model_desc_equal(&d, &full));
    tlbf_model_desc_free(&d);
    assert_string_equal(full.name, "rich");
    assert_int_equal(full.n_bodies, 8);
    assert_int_equal(full.n_joints, 7);
    assert_int_equal(full.n_coords, 18);
    assert_int_equal(full.n_couplings, 2);
    assert_int_equal(full.n_wrap_objects, 4);
    assert_int_equal(full.n_muscles, 2);
    /* shared metadata first, then the variant's own */
    assert_int_equal(full.n_metadata, 4);
    assert_string_equal(full.metadata_keys[0], "author");
    assert_string_equal(full.metadata_keys[3], "variant_note");
    assert_string_equal(full.metadata_values[3], "everything");
    /* every joint type, with its coordinates in order */
    const tlbf_joint_type types[7] = {TLBF_JOINT_WELD,   TLBF_JOINT_PIN,  TLBF_JOINT_UNIVERSAL,
                                      TLBF_JOINT_GIMBAL, TLBF_JOINT_BALL, TLBF_JOINT_FREE,
                                      TLBF_JOINT_CUSTOM};
    for (int j = 0; j < 7; ++j)
        assert_int_equal(full.joints[j].type, types[j]);
    const tlbf_joint_desc *free_j = &full.joints[5];
    assert_int_equal(free_j->n_coords, 6);
    assert_int_equal(free_j->coords[5], tlbf_model_find_coordinate(&full, "f_tz"));
    /* motions inferred from the joints */
    assert_int_equal(full.coords[tlbf_model_find_coordinate(&full, "f_tx")].motion,
                     TLBF_MOTION_TRANSLATIONAL);
    assert_int_equal(full.coords[tlbf_model_find_coordinate(&full, "f_rx")].motion,
                     TLBF_MOTION_ROTATIONAL);
    const int qtr = tlbf_model_find_coordinate(&full, "q_tr");
    assert_int_equal(full.coords[qtr].motion, TLBF_MOTION_TRANSLATIONAL);
    assert_int_equal(full.coords[tlbf_model_find_coordinate(&full, "q_c2")].motion,
                     TLBF_MOTION_COUPLED);
    /* default ranges: +-pi for rotations, +-1 m for translations */
    assert_true(full.coords[tlbf_model_find_coordinate(&full, "q_g1")].range[1] ==
                3.14159265358979323846);
    assert_true(full.coords[tlbf_model_find_coordinate(&full, "f_ty")].range[0] == -1.0);
    /* every function type, evaluated against its definition */
    const tlbf_joint_desc *cj = &full.joints[6];
    const tlbf_function_type ft[6] = {TLBF_FN_LINEAR,      TLBF_FN_NATURAL_CUBIC_SPLINE,
                                      TLBF_FN_SIMM_SPLINE, TLBF_FN_PIECEWISE_LINEAR,
                                      TLBF_FN_POLYNOMIAL,  TLBF_FN_CONSTANT};
    for (int a = 0; a < 6; ++a)
        assert_int_equal(cj->axes[a].function.type, ft[a]);
    const double x2[2] = {0.4, -0.6};
    assert_near(tlbf_function_value(&cj->axes[0].function, x2), (0.4 - 0.3 + 0.01), 1e-15);
    const double xs = 0.5;
    assert_near(tlbf_function_value(&cj->axes[1].function, &xs), 0.2, 1e-15);
    const double xc = 1.0;
    assert_near(tlbf_function_value(&cj->axes[2].function, &xc), (-1.5 * -0.1), 1e-15);
    const double xt = 0.015;
    assert_near(tlbf_function_value(&cj->axes[3].function, &xt), 0.0125, 1e-15);
    assert_near(tlbf_function_value(&cj->axes[4].function, &xt) -
                    (0.001 + 0.5 * xt - 3.0 * xt * xt + 20.0 * xt * xt * xt),
                0.0, 1e-15);
    assert_near(tlbf_function_value(&cj->axes[5].function, NULL), 0.002, 1e-17);
    assert_int_equal(cj->axes[0].n_coords, 2);
    assert_int_equal(cj->axes[5].n_coords, 0);
    /* couplings */
    assert_int_equal(full.couplings[0].n_independent, 2);
    assert_false(full.couplings[1].active);
    /* path points of every type */
    const tlbf_muscle_desc *m = &full.muscles[0];
    assert_int_equal(m->n_points, 4);
    assert_int_equal(m->points[0].type, TLBF_POINT_FIXED);
    assert_int_equal(m->points[1].type, TLBF_POINT_CONDITIONAL);
    assert_int_equal(m->points[1].coordinate, 0);
    assert_true(m->points[1].range[0] == -0.638791);
    assert_int_equal(m->points[2].type, TLBF_POINT_MOVING);
    assert_int_equal(m->points[2].moving_coordinate[0], 0);
    assert_int_equal(m->points[2].moving_coordinate[1], -1);
    assert_int_equal(m->points[2].moving_function[1].n_args, 0);
    assert_int_equal(m->points[3].type, TLBF_POINT_FIXED);
    assert_int_equal(m->n_wraps, 3);
    assert_int_equal(m->wraps[2].range[0], 2);
    assert_int_equal(m->wraps[2].range[1], -1);
    assert_false(full.wrap_objects[2].active);
    assert_string_equal(full.wrap_objects[1].quadrant, "-x");
    assert_true(full.wrap_objects[3].outer_radius == 0.019);
    assert_true(full.meshes[0].offset.rotation_xyz[1] == 1.5707963267948966);
    assert_true(full.meshes[1].scale[2] == 1.0);
    /* 18 coordinates, one locked, one active coupling with an unlocked dependent */
    assert_int_equal(tlbf_model_dof(&full), 16);
    check_round_trip(&full);

    /* variants with a base: top-level keys replace, metadata merges */
    tlbf_model_desc nm, zg;
    read_ok("rich.json", "no_muscles", &nm);
    assert_string_equal(nm.name, "rich without muscles");
    assert_int_equal(nm.n_muscles, 0);
    assert_int_equal(nm.n_bodies, 8);
    assert_true(nm.gravity[1] == -9.80665 && nm.gravity[2] == 0.0);
    assert_int_equal(nm.n_metadata, 5);
    assert_string_equal(nm.metadata_values[3], "skeleton only");
    assert_string_equal(nm.metadata_keys[4], "extra");
    read_ok("rich.json", "zero_g", &zg);
    assert_string_equal(zg.name, "rich without muscles");
    assert_true(zg.gravity[0] == 0 && zg.gravity[1] == 0 && zg.gravity[2] == 0);
    assert_int_equal(zg.n_muscles, 0);
    assert_false(tlbf_model_desc_equal(&nm, &zg));
    zg.gravity[1] = nm.gravity[1];
    assert_true(tlbf_model_desc_equal(&nm, &zg));
    check_round_trip(&nm);
    tlbf_model_desc_free(&nm);
    tlbf_model_desc_free(&zg);
    tlbf_model_desc_free(&full);
}

/* Numbers that only survive with 17 significant digits, built in C. */
static void test_round_trip_exact_numbers(void **state)
{
    (void)state;
    tlbf_model_desc d;
    tlbf_error err;
    read_ok("arm2.json", NULL, &d);
    d.bodies[1].mass = 1.0 / 3.0;
    d.bodies[1].mass_center[0] = 1e-300;
    d.bodies[1].mass_center[2] = -0.0;
    d.bodies[2].inertia[0] = nextafter(0.02, 1.0);
    d.coords[0].default_value = 4.9406564584124654e-324; /* smallest subnormal */
    d.coords[0].range[1] = 1e300;
    d.joints[0].in_parent.rotation_xyz[2] = 3.14159265358979323846;
    d.muscles[0].params[0].value = 123456789.12345678;
    d.gravity[0] = 2.0; /* integral values must come back as the same doubles */
    check_round_trip(&d);
    /* a name with quotes, backslashes and UTF-8 */
    free(d.muscles[1].name);
    d.muscles[1].name = strdup("tri\"ceps\\ \xc3\xa9");
    check_round_trip(&d);
    /* a non-finite number cannot be written */
    d.bodies[2].mass_center[1] = NAN;
    char *text = (char *)1;
    int rc = tlbf_model_write_json_string(&d, &text, &err);
    assert_int_equal(rc, TLBF_ENUMERIC);
    assert_null(text);
    assert_non_null(
        strstr(err.message, "bodies[2] 'forearm' is nan: JSON cannot hold non-finite numbers"));
    tlbf_model_desc_free(&d);
}

static void expect_file_error(const char *file, const char *variant, int code, const char *needle)
{
    tlbf_model_desc d;
    tlbf_error err;
    tlbf_error_clear(&err);
    memset(&d, 0x5a, sizeof d);
    const int rc = tlbf_model_read_json(model_path(file), variant, &d, &err);
    if (rc != code || !strstr(err.message, needle))
        fail_msg("%s: expected %d with \"%s\"; got %d \"%s\"", file, code, needle, rc, err.message);
    assert_int_equal(err.code, rc);
    /* the description is left empty (safe to free) */
    assert_int_equal(d.n_bodies, 0);
    assert_null(d.bodies);
    tlbf_model_desc_free(&d);
}

static void expect_text_error(const char *text, const char *variant, int code, const char *needle)
{
    tlbf_model_desc d;
    tlbf_error err;
    tlbf_error_clear(&err);
    const int rc = tlbf_model_read_json_string(text, "inline.json", variant, &d, &err);
    if (rc != code || !strstr(err.message, needle))
        fail_msg("expected %d with \"%s\"; got %d \"%s\"", code, needle, rc, err.message);
    tlbf_model_desc_free(&d);
}

static void test_bad_files(void **state)
{
    (void)state;
    /* the missing comma is on line 5, column 5 */
    expect_file_error("bad/malformed.json", NULL, TLBF_EPARSE, "malformed.json:5:");
    expect_file_error("bad/malformed.json", NULL, TLBF_EPARSE, "']' expected");
    expect_file_error("bad/unknown_joint_type.json", NULL, TLBF_EINVAL,
                      "unknown_joint_type.json: joints[1] 'elbow': unknown joint type 'hinge' "
                      "(weld, pin, universal, gimbal, ball, free, custom)");
    expect_file_error("bad/missing_parent.json", NULL, TLBF_EINVAL,
                      "missing_parent.json: joints[0] 'shoulder': missing 'parent'");
    expect_file_error(
        "bad/unknown_parent.json", NULL, TLBF_EINVAL,
        "unknown_parent.json: joints[0] 'shoulder': parent 'torso' is not a body of the model");
    expect_file_error("bad/cyclic.json", NULL, TLBF_EINVAL,
                      "cyclic.json: bodies[0] 'a': cyclic joint graph, not reachable from ground "
                      "(parent chain 'a' -ja-> 'b' -jb-> 'a')");
    expect_file_error("bad/duplicate_coordinate.json", NULL, TLBF_EINVAL,
                      "duplicate_coordinate.json: coordinates[1] 'q': coordinate name 'q' used "
                      "twice (also coordinates[0])");
    expect_file_error("bad/negative_mass.json", NULL, TLBF_ENUMERIC,
                      "negative_mass.json: bodies[1] 'humerus': mass -1 must be positive");
    expect_file_error("bad/bad_inertia.json", NULL, TLBF_ENUMERIC,
                      "bad_inertia.json: bodies[0] 'upper': inertia is not physical: principal "
                      "moments 0.01 0.01 0.03 violate the triangle inequality");
    expect_file_error("bad/nan_string.json", NULL, TLBF_ENUMERIC,
                      "nan_string.json: bodies[0] 'upper': 'mass' must be a finite number, not the "
                      "string \"nan\" (JSON has no NaN or infinity)");
    /* jansson reports the overflow as a syntax error with its position */
    expect_file_error("bad/overflow.json", NULL, TLBF_EPARSE, "overflow.json:4:");
    expect_file_error("bad/overflow.json", NULL, TLBF_EPARSE, "real number overflow");
    expect_file_error("bad/unknown_coupling_coordinate.json", NULL, TLBF_EINVAL,
                      "unknown_coupling_coordinate.json: couplings[0] 'elbow_follows': "
                      "independent[0] 'q_shoulder' is not a coordinate of the model");
    expect_file_error("no_such_file.json", NULL, TLBF_EIO, "no_such_file.json: cannot open");
    /* variants */
    expect_file_error("rich.json", "lite", TLBF_EINVAL,
                      "rich.json: no variant 'lite' (the file has: full, no_muscles, zero_g)");
    expect_file_error("arm2.json", "full", TLBF_EINVAL,
                      "arm2.json: variant 'full' requested, but the file has no variants");
}

static void test_bad_text(void **state)
{
    (void)state;
    const char *base_ok =
        "{\"bodies\": [{\"name\": \"b\", \"mass\": 1}], \"coordinates\": [{\"name\": \"q\"}],"
        " \"joints\": [{\"name\": \"j\", \"type\": \"pin\", \"parent\": \"ground\", \"child\": "
        "\"b\","
        " \"coordinates\": [\"q\"]}]}";
    tlbf_model_desc d;
    tlbf_error err;
    assert_int_equal(tlbf_model_read_json_string(base_ok, "ok.json", NULL, &d, &err), 0);
    assert_int_equal(d.n_bodies, 2);
    tlbf_model_desc_free(&d);
    expect_text_error("{\"bodys\": []}", NULL, TLBF_EINVAL,
                      "inline.json: model: unknown key 'bodys' (allowed: format, name,");
    expect_text_error("[1, 2]", NULL, TLBF_EPARSE,
                      "inline.json: the top level must be a JSON object");
    expect_text_error("{\"name\": \"x\", \"name\": \"y\"}", NULL, TLBF_EPARSE, "inline.json:1:");
    expect_text_error(
        "{\"bodies\": [{\"name\": \"ground\", \"mass\": 1}]}", NULL, TLBF_EINVAL,
        "bodies[0] 'ground': a body named 'ground' exists already (the ground is implicit)");
    expect_text_error("{\"bodies\": [{\"name\": \"b\", \"mass\": 1, \"inertia\": [1, 2]}]}", NULL,
                      TLBF_EINVAL,
                      "bodies[0] 'b': 'inertia' must be an array of 6 numbers, not an array of 2");
    expect_text_error("{\"gravity\": [0, \"-inf\", 0]}", NULL, TLBF_ENUMERIC,
                      "model: 'gravity[1]' must be a finite number, not the string \"-inf\"");
    expect_text_error(
        "{\"bodies\": [{\"name\": \"b\", \"mass\": 1}], \"coordinates\": [{\"name\": \"q\"}]}",
        NULL, TLBF_EINVAL, "coordinates[0] 'q': no joint lists it in its 'coordinates'");
    expect_text_error(
        "{\"bodies\": [{\"name\": \"b\", \"mass\": 1}], \"coordinates\": [{\"name\": \"q\"}],"
        " \"joints\": [{\"name\": \"j\", \"type\": \"custom\", \"parent\": \"ground\", \"child\": "
        "\"b\","
        " \"coordinates\": [\"q\"], \"axes\": [{\"type\": \"rotation\", \"axis\": [0, 0, 1],"
        " \"coordinates\": [\"q\"], \"function\": {\"type\": \"simm_spline\", \"x\": [0, 1, 1], "
        "\"y\": [0, 1, 2]}}]}]}",
        NULL, TLBF_EINVAL,
        "joints[0] 'j': axes[0]: function: simm_spline function: knots must be strictly "
        "increasing, but x[2] = 1 <= x[1] = 1");
    expect_text_error(
        "{\"bodies\": [{\"name\": \"b\", \"mass\": 1}], \"coordinates\": [{\"name\": \"q\"}],"
        " \"joints\": [{\"name\": \"j\", \"type\": \"custom\", \"parent\": \"ground\", \"child\": "
        "\"b\","
        " \"coordinates\": [\"q\"], \"axes\": [{\"type\": \"rotation\", \"axis\": [0, 0, 1],"
        " \"coordinates\": [\"q\"], \"function\": {\"type\": \"spline\"}}]}]}",
        NULL, TLBF_EINVAL, "joints[0] 'j': axes[0]: function: unknown function type 'spline'");
    expect_text_error(
        "{\"bodies\": [{\"name\": \"b\", \"mass\": 1}], \"coordinates\": [{\"name\": \"q\"}],"
        " \"joints\": [{\"name\": \"j\", \"type\": \"pin\", \"parent\": \"ground\", \"child\": "
        "\"b\","
        " \"coordinates\": [\"q\"]}],"
        " \"couplings\": [{\"name\": \"c\", \"dependent\": \"q\", \"independent\": [\"q\"],"
        " \"function\": {\"type\": \"linear\", \"coefficients\": [1, 0]}}]}",
        NULL, TLBF_EINVAL,
        "couplings[0] 'c': dependent coordinate 'q' is also among its independents");
    expect_text_error(
        "{\"bodies\": [{\"name\": \"b\", \"mass\": 1}], \"coordinates\": [{\"name\": \"q\"}],"
        " \"joints\": [{\"name\": \"j\", \"type\": \"pin\", \"parent\": \"ground\", \"child\": "
        "\"b\","
        " \"coordinates\": [\"q\"]}],"
        " \"couplings\": [{\"name\": \"c\", \"dependent\": \"q\", \"independent\": [\"q\"],"
        " \"function\": {\"type\": \"linear\", \"coefficients\": [1, 0, 2]}}]}",
        NULL, TLBF_EINVAL,
        "a linear function of 1 coordinate needs 2 coefficients (one slope per coordinate, then "
        "the intercept), not 3");
    /* variant errors */
    expect_text_error("{\"variants\": {\"a\": {}, \"b\": {}}}", NULL, TLBF_EINVAL,
                      "inline.json: the file has 2 variants and no 'default_variant': choose one");
    expect_text_error("{\"variants\": {\"a\": {\"base\": \"b\"}, \"b\": {\"base\": \"a\"}}, "
                      "\"default_variant\": \"a\"}",
                      NULL, TLBF_EINVAL, "the 'base' chain of");
    expect_text_error("{\"variants\": {\"a\": {}}, \"default_variant\": \"z\"}", NULL, TLBF_EINVAL,
                      "default_variant 'z' is not one of the variants");
    expect_text_error("{\"variants\": {\"a\": {\"bodies\": [{\"name\": \"b\", \"mass\": -3}]}}}",
                      NULL, TLBF_ENUMERIC,
                      "inline.json: variant 'a': bodies[0] 'b': mass -3 must be positive");
    /* a single variant is the default; its key names the model */
    assert_int_equal(
        tlbf_model_read_json_string("{\"variants\": {\"solo\": {}}}", "v.json", NULL, &d, &err), 0);
    assert_string_equal(d.name, "solo");
    tlbf_model_desc_free(&d);
}

/* tlbf_model_read dispatches on the extension. */
static void test_read_dispatch(void **state)
{
    (void)state;
    tlbf_model_desc d;
    tlbf_error err;
    assert_int_equal(tlbf_model_read(model_path("arm2.json"), NULL, NULL, &d, NULL, &err), 0);
    assert_string_equal(d.name, "arm2");
    tlbf_model_desc_free(&d);
    assert_int_equal(tlbf_model_read("model.osim", "v", NULL, &d, NULL, &err), TLBF_EINVAL);
    assert_non_null(strstr(err.message, "model.osim: OpenSim files have no variants"));
}

/* OpenSim models from the reference data survive the JSON round trip
 * exactly. */
static void test_osim_round_trip(void **state)
{
    (void)state;
    tlbf_model_desc d;
    tlbf_error err;
    TLBF_REQUIRE_DATA(arm26, "arm26/arm26.osim");
    TLBF_REQUIRE_DATA(upper_limb, "holzbaur2005_upper_limb/upper_limb.osim");
    const char *files[2] = {arm26, upper_limb};
    for (int f = 0; f < 2; ++f) {
        tlbf_notes notes = {0, NULL};
        tlbf_osim_options opt = {0};
        int rc = tlbf_model_read(files[f], NULL, &opt, &d, &notes, &err);
        tlbf_notes_free(&notes);
        if (rc) fail_msg("%s: %s", files[f], err.message);
        assert_true(d.n_bodies > 2 && d.n_muscles > 0);
        print_message("%s: %d bodies, %d coordinates, %d muscles, %d wrap objects round trip\n",
                      files[f], d.n_bodies, d.n_coords, d.n_muscles, d.n_wrap_objects);
        check_round_trip(&d);
        tlbf_model_desc_free(&d);
    }
}

/* The complete example of docs/model-format.md reads, and is arm2.json. */
static void test_doc_example(void **state)
{
    (void)state;
    FILE *f = fopen(tlbf_test_source("docs/model-format.md"), "rb");
    assert_non_null(f);
    static char doc[1 << 17];
    const size_t n = fread(doc, 1, sizeof doc - 1, f);
    fclose(f);
    doc[n] = '\0';
    const char *sec = strstr(doc, "## A complete example");
    assert_non_null(sec);
    const char *start = strstr(sec, "```json\n");
    assert_non_null(start);
    start += 8;
    const char *end = strstr(start, "```");
    assert_non_null(end);
    char *text = strndup(start, (size_t)(end - start));
    tlbf_model_desc a, b;
    tlbf_error err;
    if (tlbf_model_read_json_string(text, "model-format.md", NULL, &a, &err))
        fail_msg("%s", err.message);
    free(text);
    read_ok("arm2.json", NULL, &b);
    assert_true(tlbf_model_desc_equal(&a, &b));
    tlbf_model_desc_free(&a);
    tlbf_model_desc_free(&b);
}

/* Robustness: thousands of corrupted copies of rich.json (bytes replaced,
 * inserted, deleted, truncated; fixed seed). Each either reads - and then
 * round-trips exactly - or fails with a code and a message naming the file.
 * Crashes, leaks and undefined behaviour show under ASan/UBSan in CI. */
static void test_corrupted_inputs(void **state)
{
    (void)state;
    FILE *f = fopen(model_path("rich.json"), "rb");
    assert_non_null(f);
    static char orig[1 << 16];
    const size_t n = fread(orig, 1, sizeof orig - 1, f);
    fclose(f);
    static char buf[(1 << 16) + 64];
    const char alphabet[] = "{}[]\":,0123456789.eE-+ntfalsrugxyz\\ \n";
    unsigned long long seed = 0x9E3779B97F4A7C15ull;
    int accepted = 0, rejected = 0;
    for (int trial = 0; trial < 3000; ++trial) {
        memcpy(buf, orig, n);
        size_t len = n;
        const int edits = 1 + trial % 4;
        for (int e = 0; e < edits; ++e) {
            seed = seed * 6364136223846793005ull + 1442695040888963407ull;
            const size_t pos = (size_t)(seed >> 33) % len;
            const int op = (int)((seed >> 20) % 4);
            const char ch = alphabet[(seed >> 8) % (sizeof alphabet - 1)];
            if (op == 0) {
                buf[pos] = ch;
            } else if (op == 1 && len + 1 < sizeof buf) {
                memmove(buf + pos + 1, buf + pos, len - pos);
                buf[pos] = ch;
                ++len;
            } else if (op == 2 && len > 1) {
                memmove(buf + pos, buf + pos + 1, len - pos - 1);
                --len;
            } else {
                len = pos + 1;
            }
        }
        buf[len] = '\0';
        tlbf_model_desc d;
        tlbf_error err;
        tlbf_error_clear(&err);
        int rc = tlbf_model_read_json_string(buf, "corrupt.json", NULL, &d, &err);
        if (rc == 0) {
            ++accepted;
            char *text = NULL;
            tlbf_model_desc b;
            assert_int_equal(tlbf_model_write_json_string(&d, &text, &err), 0);
            assert_int_equal(tlbf_model_read_json_string(text, "again.json", NULL, &b, &err), 0);
            assert_true(tlbf_model_desc_equal(&d, &b));
            free(text);
            tlbf_model_desc_free(&b);
            tlbf_model_desc_free(&d);
        } else {
            ++rejected;
            assert_below(rc, 0);
            assert_int_equal(err.code, rc);
            assert_true(strncmp(err.message, "corrupt.json:", 13) == 0);
            assert_null(d.bodies);
        }
    }
    print_message("corrupted inputs: %d read and round-tripped, %d rejected with a message\n",
                  accepted, rejected);
    assert_true(accepted > 0 && rejected > 0);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_arm2),
        cmocka_unit_test(test_doc_example),
        cmocka_unit_test(test_rich_variants_round_trip),
        cmocka_unit_test(test_round_trip_exact_numbers),
        cmocka_unit_test(test_bad_files),
        cmocka_unit_test(test_bad_text),
        cmocka_unit_test(test_corrupted_inputs),
        cmocka_unit_test(test_read_dispatch),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_osim_round_trip),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, NULL, NULL);
}
