/* test_model_desc.c - model description lifecycle, equality, lookups,
 * validation (each failure asserts its code and message) and DoF counts. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"
#include "tlbf_model.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A 2-link planar arm on pins (shoulder, elbow) plus a welded base with zero
 * mass, a coupled third coordinate on a custom wrist, a muscle and a wrap. */
static void build_arm(tlbf_model_desc *d)
{
    tlbf_error err;
    assert_int_equal(tlbf_model_desc_init(d, "arm", &err), 0);
    free(d->source);
    d->source = strdup("arm_test.json");
    const int base = tlbf_model_add_body(d, "base", &err);
    const int upper = tlbf_model_add_body(d, "upper", &err);
    const int lower = tlbf_model_add_body(d, "lower", &err);
    const int hand = tlbf_model_add_body(d, "hand", &err);
    assert_int_equal(base, 1);
    assert_int_equal(hand, 4);
    for (int b = 2; b <= 4; ++b) {
        d->bodies[b].mass = 1.5 + b;
        d->bodies[b].mass_center[1] = -0.15;
        d->bodies[b].inertia[0] = 0.02;
        d->bodies[b].inertia[1] = 0.004;
        d->bodies[b].inertia[2] = 0.02;
    }
    int jw = tlbf_model_add_joint(d, "weld_base", TLBF_JOINT_WELD, 0, base, &err);
    int js = tlbf_model_add_joint(d, "shoulder", TLBF_JOINT_PIN, base, upper, &err);
    int je = tlbf_model_add_joint(d, "elbow", TLBF_JOINT_PIN, upper, lower, &err);
    int jh = tlbf_model_add_joint(d, "wrist", TLBF_JOINT_CUSTOM, lower, hand, &err);
    assert_true(jw == 0 && js == 1 && je == 2 && jh == 3);
    d->joints[je].in_parent.translation[1] = -0.3;
    int qs = tlbf_model_add_coordinate(d, "q_shoulder", js, TLBF_MOTION_ROTATIONAL, &err);
    int qe = tlbf_model_add_coordinate(d, "q_elbow", je, TLBF_MOTION_ROTATIONAL, &err);
    int qw = tlbf_model_add_coordinate(d, "q_wrist", jh, TLBF_MOTION_COUPLED, &err);
    assert_int_equal(d->joints[js].n_coords, 1);
    assert_int_equal(d->joints[js].coords[0], qs);
    d->coords[qe].range[0] = 0.0;
    d->coords[qe].range[1] = 2.2689;
    /* wrist: rotation about z by the identity of q_wrist, other axes constant 0 */
    tlbf_joint_desc *w = &d->joints[jh];
    const double one = 1.0;
    for (int a = 0; a < 6; ++a) {
        w->axes[a].axis[a % 3] = 1.0;
        assert_int_equal(tlbf_function_make_constant(&w->axes[a].function, 0.0, &err), 0);
    }
    tlbf_function_free(&w->axes[2].function);
    w->axes[2].n_coords = 1;
    w->axes[2].coords[0] = qw;
    assert_int_equal(tlbf_function_make_linear(&w->axes[2].function, 1, &one, 0.0, &err), 0);
    /* q_wrist = 0.5 q_elbow */
    int c = tlbf_model_add_coupling(d, "wrist_follows_elbow", &err);
    d->couplings[c].dependent = qw;
    d->couplings[c].n_independent = 1;
    d->couplings[c].independent[0] = qe;
    const double half = 0.5;
    assert_int_equal(tlbf_function_make_linear(&d->couplings[c].function, 1, &half, 0.0, &err), 0);
    int wo = tlbf_model_add_wrap_object(d, "elbow_cyl", TLBF_WRAP_CYLINDER, upper, &err);
    d->wrap_objects[wo].radius = 0.02;
    d->wrap_objects[wo].length = 0.05;
    int m = tlbf_model_add_muscle(d, "flexor", "Thelen2003Muscle", &err);
    tlbf_muscle_desc *mu = &d->muscles[m];
    mu->max_isometric_force = 600;
    mu->optimal_fiber_length = 0.12;
    mu->tendon_slack_length = 0.2;
    assert_int_equal(tlbf_muscle_add_point(mu, "origin", TLBF_POINT_FIXED, upper, &err), 0);
    assert_int_equal(tlbf_muscle_add_point(mu, "insertion", TLBF_POINT_FIXED, lower, &err), 1);
    mu->points[0].location[1] = -0.05;
    mu->points[1].location[1] = -0.04;
    assert_int_equal(tlbf_muscle_add_param(mu, "FmaxTendonStrain", 0.033, &err), 0);
    assert_int_equal(tlbf_muscle_add_wrap(mu, wo, "hybrid", -1, -1, &err), 0);
    assert_int_equal(tlbf_model_add_mesh(d, "humerus.stl", upper, &err), 0);
    assert_int_equal(tlbf_model_add_metadata(d, "source", "hand written", &err), 0);
}

static void expect_invalid(const tlbf_model_desc *d, int flags, int code, const char *needle)
{
    tlbf_error err;
    tlbf_error_clear(&err);
    const int rc = tlbf_model_desc_validate_ex(d, flags, &err);
    if (rc != code || !strstr(err.message, needle)) {
        print_error("expected %d containing \"%s\"; got %d \"%s\"\n", code, needle, rc,
                    err.message);
        fail();
    }
    assert_int_equal(err.code, rc);
}

static void test_init_and_lookup(void **state)
{
    (void)state;
    tlbf_model_desc d;
    tlbf_error err;
    assert_int_equal(tlbf_model_desc_init(&d, "empty", &err), 0);
    assert_int_equal(d.n_bodies, 1);
    assert_string_equal(d.bodies[0].name, "ground");
    assert_true(d.gravity[1] == -9.80665 && d.gravity[0] == 0.0);
    assert_int_equal(tlbf_model_desc_validate(&d, &err), 0);
    assert_int_equal(tlbf_model_dof(&d), 0);
    tlbf_model_desc_free(&d);
    assert_null(d.bodies);

    build_arm(&d);
    assert_int_equal(tlbf_model_find_body(&d, "lower"), 3);
    assert_int_equal(tlbf_model_find_body(&d, "nope"), -1);
    assert_int_equal(tlbf_model_find_joint(&d, "elbow"), 2);
    assert_int_equal(tlbf_model_find_coordinate(&d, "q_wrist"), 2);
    assert_int_equal(tlbf_model_find_muscle(&d, "flexor"), 0);
    assert_int_equal(tlbf_model_find_coupling(&d, "wrist_follows_elbow"), 0);
    assert_int_equal(tlbf_model_find_wrap_object(&d, "elbow_cyl"), 0);
    assert_int_equal(tlbf_model_find_coordinate(&d, NULL), -1);
    tlbf_model_desc_free(&d);
}

static void test_validate_good_and_dof(void **state)
{
    (void)state;
    tlbf_model_desc d;
    tlbf_error err;
    build_arm(&d);
    if (tlbf_model_desc_validate(&d, &err) != 0) fail_msg("%s", err.message);
    /* 3 unlocked coordinates, one active coupling */
    assert_int_equal(tlbf_model_unlocked_coordinates(&d), 3);
    assert_int_equal(tlbf_model_dof(&d), 2);
    d.couplings[0].active = 0;
    assert_int_equal(tlbf_model_dof(&d), 3);
    d.couplings[0].active = 1;
    d.coords[2].locked = 1; /* a locked dependent removes no further DoF */
    assert_int_equal(tlbf_model_unlocked_coordinates(&d), 2);
    assert_int_equal(tlbf_model_dof(&d), 2);
    d.coords[0].locked = 1;
    assert_int_equal(tlbf_model_dof(&d), 1);
    /* a thin rod (one principal moment 0) is physical; so is a rotated inertia */
    d.bodies[2].inertia[0] = 0.0;
    d.bodies[2].inertia[1] = 0.01;
    d.bodies[2].inertia[2] = 0.01;
    assert_int_equal(tlbf_model_desc_validate(&d, &err), 0);
    /* diag(1, 2, 2.5) rotated 30 deg about z: Ixx' = 1.25, Iyy' = 1.75, Ixy' = -sqrt(3)/4 */
    const double r3 = sqrt(3.0) / 4.0;
    const double rot[6] = {1.25, 1.75, 2.5, r3, 0.0, 0.0};
    memcpy(d.bodies[3].inertia, rot, sizeof rot);
    assert_int_equal(tlbf_model_desc_validate(&d, &err), 0);
    tlbf_model_desc_free(&d);
}

static void test_copy_and_equal(void **state)
{
    (void)state;
    tlbf_model_desc a, b;
    tlbf_error err;
    build_arm(&a);
    assert_int_equal(tlbf_model_desc_copy(&b, &a, &err), 0);
    assert_true(tlbf_model_desc_equal(&a, &b));
    assert_true(b.bodies != a.bodies && b.muscles[0].points != a.muscles[0].points);
    assert_true(b.couplings[0].function.c != a.couplings[0].function.c);
    /* provenance is not part of the model */
    free(b.source);
    b.source = strdup("elsewhere.osim");
    b.bodies[2].loc.line = 77;
    assert_true(tlbf_model_desc_equal(&a, &b));
    /* each of these is a different model */
    b.bodies[2].mass = nextafter(b.bodies[2].mass, 10.0);
    assert_false(tlbf_model_desc_equal(&a, &b));
    b.bodies[2].mass = a.bodies[2].mass;
    assert_true(tlbf_model_desc_equal(&a, &b));
    b.joints[3].axes[2].function.c[0] = 1.0000000000000002;
    assert_false(tlbf_model_desc_equal(&a, &b));
    b.joints[3].axes[2].function.c[0] = 1.0;
    b.muscles[0].points[1].location[2] = 1e-3;
    assert_false(tlbf_model_desc_equal(&a, &b));
    b.muscles[0].points[1].location[2] = 0.0;
    b.muscles[0].params[0].value = 0.034;
    assert_false(tlbf_model_desc_equal(&a, &b));
    b.muscles[0].params[0].value = 0.033;
    free(b.metadata_values[0]);
    b.metadata_values[0] = strdup("other");
    assert_false(tlbf_model_desc_equal(&a, &b));
    free(b.metadata_values[0]);
    b.metadata_values[0] = strdup("hand written");
    b.wrap_objects[0].length = 0.06;
    assert_false(tlbf_model_desc_equal(&a, &b));
    b.wrap_objects[0].length = 0.05;
    b.wrap_objects[0].radii[1] = 9.0; /* unused by a cylinder */
    assert_true(tlbf_model_desc_equal(&a, &b));
    tlbf_model_desc_free(&b);
    tlbf_model_desc_free(&a);
}

static void test_validate_bodies(void **state)
{
    (void)state;
    tlbf_model_desc d;
    build_arm(&d);
    d.bodies[2].mass = -1;
    expect_invalid(&d, 0, TLBF_ENUMERIC,
                   "arm_test.json: bodies[2] 'upper': mass -1 must be positive");
    expect_invalid(&d, TLBF_VALIDATE_KINEMATIC, TLBF_ENUMERIC,
                   "bodies[2] 'upper': mass -1 must be positive");
    d.bodies[2].mass = 0;
    expect_invalid(&d, 0, TLBF_ENUMERIC, "bodies[2] 'upper': mass 0 must be positive");
    assert_int_equal(tlbf_model_desc_validate_ex(&d, TLBF_VALIDATE_KINEMATIC, NULL), 0);
    d.bodies[2].mass = 2;
    assert_int_equal(d.bodies[1].mass, 0); /* the welded base: zero mass is fine */
    assert_int_equal(tlbf_model_desc_validate(&d, NULL), 0);
    d.bodies[2].loc.line = 42;
    d.bodies[2].inertia[0] = 1;
    d.bodies[2].inertia[1] = 1;
    d.bodies[2].inertia[2] = 3;
    expect_invalid(&d, 0, TLBF_ENUMERIC,
                   "arm_test.json:42: bodies[2] 'upper': inertia is not physical: principal "
                   "moments 1 1 3 violate the triangle inequality");
    /* the diagonal (1 1 1) passes a diagonal-only check; the product 0.9
     * makes the principal moments 0.1 1 1.9, which violate the inequality */
    d.bodies[2].inertia[2] = 1;
    d.bodies[2].inertia[3] = 0.9;
    expect_invalid(&d, 0, TLBF_ENUMERIC, "violate the triangle inequality (0.1 + 1 < 1.9)");
    d.bodies[2].inertia[3] = 2.0; /* principal moments -1 1 3 */
    expect_invalid(&d, 0, TLBF_ENUMERIC, "principal moment -1 < 0");
    d.bodies[2].inertia[3] = 0;
    d.bodies[3].mass_center[2] = NAN;
    expect_invalid(&d, 0, TLBF_ENUMERIC, "bodies[3] 'lower': mass_center is not finite");
    d.bodies[3].mass_center[2] = 0;
    d.bodies[4].mass = INFINITY;
    expect_invalid(&d, 0, TLBF_ENUMERIC, "bodies[4] 'hand': mass inf is not finite");
    d.bodies[4].mass = 1;
    d.bodies[4].inertia[5] = NAN;
    expect_invalid(&d, 0, TLBF_ENUMERIC, "bodies[4] 'hand': inertia is not finite");
    d.bodies[4].inertia[5] = 0;
    free(d.bodies[4].name);
    d.bodies[4].name = strdup("upper");
    expect_invalid(&d, 0, TLBF_EINVAL, "bodies[4] 'upper': name already used by bodies[2]");
    free(d.bodies[4].name);
    d.bodies[4].name = strdup("hand");
    d.gravity[1] = NAN;
    expect_invalid(&d, 0, TLBF_ENUMERIC, "gravity is not finite");
    d.gravity[1] = -9.8;
    /* the source falls back to the model name */
    free(d.source);
    d.source = strdup("");
    d.bodies[2].mass = -2;
    expect_invalid(&d, 0, TLBF_ENUMERIC, "arm:42: bodies[2] 'upper': mass -2");
    tlbf_model_desc_free(&d);
}

static void test_validate_topology(void **state)
{
    (void)state;
    tlbf_model_desc d;
    tlbf_error err;
    build_arm(&d);
    d.joints[2].type = (tlbf_joint_type)42;
    expect_invalid(&d, 0, TLBF_EINVAL, "joints[2] 'elbow': unknown joint type 42");
    d.joints[2].type = TLBF_JOINT_PIN;
    d.joints[2].parent = 9;
    expect_invalid(&d, 0, TLBF_EINVAL, "joints[2] 'elbow': parent body index 9 does not exist");
    /* cycle: upper's parent is lower and lower's parent is upper */
    d.joints[2].parent = 2;
    d.joints[1].parent = 3;
    expect_invalid(&d, 0, TLBF_EINVAL, "cyclic joint graph");
    tlbf_error_clear(&err);
    tlbf_model_desc_validate(&d, &err);
    assert_non_null(
        strstr(err.message, "(parent chain 'upper' -shoulder-> 'lower' -elbow-> 'upper')"));
    d.joints[1].parent = 1;
    /* a body with two parent joints */
    d.joints[3].child = 2;
    expect_invalid(&d, 0, TLBF_EINVAL,
                   "joints[3] 'wrist': body 'upper' is already the child of joint 'shoulder'");
    d.joints[3].child = 4;
    /* a body no joint reaches */
    d.joints[3].child = 0;
    expect_invalid(&d, 0, TLBF_EINVAL, "the ground cannot be a joint's child");
    int extra = tlbf_model_add_body(&d, "floating", &err);
    d.bodies[extra].mass = 1;
    d.joints[3].child = 4;
    expect_invalid(&d, 0, TLBF_EINVAL, "bodies[5] 'floating': no joint connects it");
    d.n_bodies--;
    free(d.bodies[5].name);
    assert_int_equal(tlbf_model_desc_validate(&d, &err), 0);
    /* wrong number of coordinates for the type */
    d.joints[2].type = TLBF_JOINT_UNIVERSAL;
    expect_invalid(&d, 0, TLBF_EINVAL, "joints[2] 'elbow': has 1 coordinates, its type needs 2");
    d.joints[2].type = TLBF_JOINT_PIN;
    tlbf_model_desc_free(&d);
}

static void test_validate_coordinates_and_couplings(void **state)
{
    (void)state;
    tlbf_model_desc d;
    build_arm(&d);
    free(d.coords[1].name);
    d.coords[1].name = strdup("q_shoulder");
    expect_invalid(&d, 0, TLBF_EINVAL,
                   "coordinates[1] 'q_shoulder': name already used by coordinates[0]");
    free(d.coords[1].name);
    d.coords[1].name = strdup("q_elbow");
    d.coords[1].range[0] = 3;
    expect_invalid(&d, 0, TLBF_EINVAL, "coordinates[1] 'q_elbow': range [3, 2.2689] has min > max");
    d.coords[1].range[0] = NAN;
    expect_invalid(&d, 0, TLBF_ENUMERIC,
                   "coordinates[1] 'q_elbow': range, default_value or default_speed is not finite");
    d.coords[1].range[0] = 0;
    d.coords[1].default_speed = -INFINITY;
    expect_invalid(&d, 0, TLBF_ENUMERIC, "coordinates[1] 'q_elbow'");
    d.coords[1].default_speed = 0;
    d.coords[1].joint = 7;
    expect_invalid(&d, 0, TLBF_EINVAL,
                   "joints[2] 'elbow': coordinate 'q_elbow' belongs to joint index 7");
    d.coords[1].joint = 2;
    tlbf_coupling_desc *c = &d.couplings[0];
    c->independent[0] = 2;
    expect_invalid(&d, 0, TLBF_EINVAL,
                   "couplings[0] 'wrist_follows_elbow': dependent coordinate 'q_wrist' is also "
                   "among its independents");
    c->independent[0] = 11;
    expect_invalid(
        &d, 0, TLBF_EINVAL,
        "couplings[0] 'wrist_follows_elbow': independent coordinate index 11 does not exist");
    c->independent[0] = 1;
    c->n_independent = 2;
    c->independent[1] = 0;
    expect_invalid(&d, 0, TLBF_EINVAL,
                   "couplings[0] 'wrist_follows_elbow': function takes 1 argument but 2 "
                   "coordinates are given");
    c->n_independent = 1;
    c->function.c[0] = NAN;
    expect_invalid(&d, 0, TLBF_ENUMERIC,
                   "couplings[0] 'wrist_follows_elbow': linear function: coefficient 0 is nan");
    c->function.c[0] = 0.5;
    assert_int_equal(tlbf_model_desc_validate(&d, NULL), 0);
    /* an unprepared spline is reported */
    tlbf_function_free(&c->function);
    c->function.type = TLBF_FN_SIMM_SPLINE;
    c->function.n_args = 1;
    c->function.n = 3;
    c->function.scale = 1;
    c->function.x = calloc(3, sizeof(double));
    c->function.y = calloc(3, sizeof(double));
    c->function.x[1] = 1;
    c->function.x[2] = 2;
    expect_invalid(&d, 0, TLBF_EINVAL, "couplings[0] 'wrist_follows_elbow': function not prepared");
    assert_int_equal(tlbf_function_prepare(&c->function, NULL), 0);
    assert_int_equal(tlbf_model_desc_validate(&d, NULL), 0);
    /* a second active coupling on the same dependent */
    int c2 = tlbf_model_add_coupling(&d, "again", NULL);
    d.couplings[c2].dependent = 2;
    d.couplings[c2].n_independent = 1;
    d.couplings[c2].independent[0] = 0;
    assert_int_equal(tlbf_function_make_constant(&d.couplings[c2].function, 0.1, NULL), 0);
    expect_invalid(&d, 0, TLBF_EINVAL,
                   "couplings[1] 'again': coordinate 'q_wrist' is already the dependent of "
                   "coupling 'wrist_follows_elbow'");
    d.couplings[c2].active = 0;
    assert_int_equal(tlbf_model_desc_validate(&d, NULL), 0);
    /* a custom joint's axis function with the wrong argument count */
    d.joints[3].axes[2].n_coords = 0;
    expect_invalid(
        &d, 0, TLBF_EINVAL,
        "joints[3] 'wrist': rotation3: function takes 1 argument but 0 coordinates are given");
    d.joints[3].axes[2].n_coords = 1;
    d.joints[3].axes[2].coords[0] = 0;
    expect_invalid(&d, 0, TLBF_EINVAL,
                   "joints[3] 'wrist': rotation3 uses coordinate index 0, which is not one of the "
                   "joint's coordinates");
    d.joints[3].axes[2].coords[0] = 2;
    d.joints[3].axes[2].axis[2] = 0;
    expect_invalid(&d, 0, TLBF_EINVAL, "rotation3 axis is zero");
    tlbf_model_desc_free(&d);
}

static void test_validate_muscles_wraps_meshes(void **state)
{
    (void)state;
    tlbf_model_desc d;
    build_arm(&d);
    tlbf_muscle_desc *m = &d.muscles[0];
    m->points[1].body = 8;
    expect_invalid(&d, 0, TLBF_EINVAL,
                   "muscles[0] 'flexor': path_points[1] 'insertion': body index 8 does not exist");
    m->points[1].body = 3;
    m->points[0].location[0] = NAN;
    expect_invalid(&d, 0, TLBF_ENUMERIC, "path_points[0] 'origin': location is not finite");
    m->points[0].location[0] = 0;
    m->points[1].type = TLBF_POINT_CONDITIONAL;
    m->points[1].coordinate = 1;
    m->points[1].range[0] = 1;
    m->points[1].range[1] = 0.5;
    expect_invalid(&d, 0, TLBF_EINVAL,
                   "path_points[1] 'insertion': range [1, 0.5] is not finite with min <= max");
    m->points[1].range[1] = 2;
    assert_int_equal(tlbf_model_desc_validate(&d, NULL), 0);
    m->points[1].type = TLBF_POINT_MOVING;
    m->points[1].moving_coordinate[1] = 1;
    for (int k = 0; k < 3; ++k)
        assert_int_equal(tlbf_function_make_constant(&m->points[1].moving_function[k], 0.01, NULL),
                         0);
    assert_int_equal(tlbf_model_desc_validate(&d, NULL), 0);
    tlbf_function_free(&m->points[1].moving_function[1]);
    const double s = 0.1;
    assert_int_equal(tlbf_function_make_linear(&m->points[1].moving_function[1], 1, &s, 0, NULL),
                     0);
    assert_int_equal(tlbf_model_desc_validate(&d, NULL), 0);
    m->points[1].moving_coordinate[1] = -1; /* a linear function of nothing */
    expect_invalid(
        &d, 0, TLBF_EINVAL,
        "path_points[1] 'insertion': y: function takes 1 argument but 0 coordinates are given");
    m->points[1].type = TLBF_POINT_FIXED;
    m->wraps[0].range[0] = 1;
    m->wraps[0].range[1] = 3;
    expect_invalid(&d, 0, TLBF_EINVAL,
                   "muscles[0] 'flexor': path_wraps[0]: range 1 3 outside the path's points 1..2");
    m->wraps[0].range[1] = 2;
    free(m->wraps[0].method);
    m->wraps[0].method = strdup("geodesic");
    expect_invalid(&d, 0, TLBF_EINVAL, "unknown method 'geodesic'");
    free(m->wraps[0].method);
    m->wraps[0].method = strdup("");
    assert_int_equal(tlbf_model_desc_validate(&d, NULL), 0);
    m->n_points = 1;
    expect_invalid(&d, 0, TLBF_EINVAL,
                   "muscles[0] 'flexor': a path needs at least 2 points, has 1");
    m->n_points = 2;
    m->max_isometric_force = -5;
    expect_invalid(
        &d, 0, TLBF_ENUMERIC,
        "muscles[0] 'flexor': max_isometric_force -5 must be >= 0");
    m->max_isometric_force = 5;
    m->params[0].value = NAN;
    expect_invalid(&d, 0, TLBF_ENUMERIC, "parameter 'FmaxTendonStrain' is not finite");
    m->params[0].value = 0.033;
    d.wrap_objects[0].radius = 0;
    expect_invalid(&d, 0, TLBF_ENUMERIC,
                   "wrap_objects[0] 'elbow_cyl': radius 0 must be finite and positive");
    d.wrap_objects[0].radius = 0.02;
    memcpy(d.wrap_objects[0].quadrant, "+q", 3);
    expect_invalid(&d, 0, TLBF_EINVAL, "wrap_objects[0] 'elbow_cyl': quadrant must be");
    memcpy(d.wrap_objects[0].quadrant, "-x", 3);
    d.meshes[0].frame_body = 12;
    expect_invalid(&d, 0, TLBF_EINVAL, "meshes[0] 'humerus.stl': body index 12 does not exist");
    d.meshes[0].frame_body = 2;
    d.meshes[0].scale[0] = NAN;
    expect_invalid(&d, 0, TLBF_ENUMERIC, "meshes[0] 'humerus.stl': scale or offset is not finite");
    d.meshes[0].scale[0] = 1;
    assert_int_equal(tlbf_model_desc_validate(&d, NULL), 0);
    tlbf_model_desc_free(&d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_init_and_lookup),
        cmocka_unit_test(test_validate_good_and_dof),
        cmocka_unit_test(test_copy_and_equal),
        cmocka_unit_test(test_validate_bodies),
        cmocka_unit_test(test_validate_topology),
        cmocka_unit_test(test_validate_coordinates_and_couplings),
        cmocka_unit_test(test_validate_muscles_wraps_meshes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
