/* test_model_muscles.c - what the model description carries for muscles
 * and paths (core/model): the Hill curves from .osim (1.9-era splines in
 * the muscle or its class's <defaults>, OpenSim 4 curve objects as
 * parameters) and native JSON, their round trip, the wrap surfaces the path
 * engines take (tlbf_wrap_object_surface), and bad input: each error's code
 * and its message, with the file and the line.
 *
 * References are independent of the reader: knot values come from the
 * files' text (a spline passes through its knots), expected lines from
 * counting newlines in the test's own text before the offending element,
 * expected surfaces from OpenSim's quadrant and range conventions. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"

#include "tlbf_model.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ----------------------------------------------------------- helpers */

/* 1-based line of the first occurrence of needle in text. */
static int line_of(const char *text, const char *needle)
{
    const char *at = strstr(text, needle);
    if (!at) fail_msg("test text has no '%s'", needle);
    int line = 1;
    for (const char *p = text; p < at; ++p)
        line += *p == '\n';
    return line;
}

static double fval(const tlbf_function *f, double x)
{
    return tlbf_function_value(f, &x);
}

static double param(const tlbf_muscle_desc *m, const char *name)
{
    for (int i = 0; i < m->n_params; ++i)
        if (!strcmp(m->params[i].name, name)) return m->params[i].value;
    fail_msg("muscle %s has no parameter %s", m->name, name);
    return NAN;
}

static int has_note(const tlbf_notes *n, const char *a)
{
    for (int i = 0; i < n->count; ++i)
        if (strstr(n->lines[i], a)) return 1;
    return 0;
}

static int read_osim_text(const char *text, tlbf_model_desc *d, tlbf_notes *n, tlbf_error *err)
{
    memset(n, 0, sizeof *n);
    tlbf_error_clear(err);
    int rc = tlbf_model_read_osim_memory(text, strlen(text), "t.osim", NULL, d, n, err);
    if (rc == 0) rc = tlbf_model_desc_validate_ex(d, TLBF_VALIDATE_KINEMATIC, err);
    if (rc) {
        tlbf_model_desc_free(d);
        tlbf_notes_free(n);
    }
    return rc;
}

/* An OpenSim 4 model: body b on a pin q, wrap objects `wraps` on b, and
 * ForceSet objects `forces`. */
static char *v4_model(const char *wraps, const char *forces)
{
    static const char fmt[] =
        "<OpenSimDocument Version=\"40000\"><Model name=\"m\">\n"
        "<Ground name=\"ground\"/>\n"
        "<BodySet><objects><Body name=\"b\"><mass>1</mass><inertia>1 1 1 0 0 0</inertia>\n"
        "<WrapObjectSet><objects>\n"
        "%s"
        "</objects></WrapObjectSet></Body></objects></BodySet>\n"
        "<JointSet><objects><PinJoint name=\"j\">"
        "<socket_parent_frame>/ground</socket_parent_frame>\n"
        "<socket_child_frame>/bodyset/b</socket_child_frame><coordinates>"
        "<Coordinate name=\"q\"><range>-2 2</range></Coordinate>\n"
        "</coordinates></PinJoint></objects></JointSet>\n"
        "<ForceSet><objects>\n"
        "%s"
        "</objects></ForceSet>\n"
        "</Model></OpenSimDocument>\n";
    size_t size = sizeof fmt + strlen(wraps) + strlen(forces);
    char *s = malloc(size);
    assert_non_null(s);
    snprintf(s, size, fmt, wraps, forces);
    return s;
}

/* A muscle of class cls with the given extra properties and path points
 * (two fixed points when points is NULL) and path wraps. */
static char *v4_muscle(const char *cls, const char *props, const char *points, const char *wraps)
{
    static const char fmt[] = "<%s name=\"mus\">\n"
                              "<GeometryPath><PathPointSet><objects>\n"
                              "%s"
                              "</objects></PathPointSet>\n"
                              "<PathWrapSet><objects>\n"
                              "%s"
                              "</objects></PathWrapSet></GeometryPath>\n"
                              "%s"
                              "</%s>\n";
    static const char two_points[] =
        "<PathPoint name=\"p1\"><socket_parent_frame>/ground</socket_parent_frame>"
        "<location>0 0.2 0</location></PathPoint>\n"
        "<PathPoint name=\"p2\"><socket_parent_frame>/bodyset/b</socket_parent_frame>"
        "<location>0 -0.2 0</location></PathPoint>\n";
    if (!points) points = two_points;
    size_t size = sizeof fmt + 2 * strlen(cls) + strlen(props) + strlen(points) + strlen(wraps);
    char *s = malloc(size);
    assert_non_null(s);
    snprintf(s, size, fmt, cls, points, wraps, props, cls);
    return s;
}

static const char good_props[] = "<max_isometric_force>300</max_isometric_force>\n"
                                 "<optimal_fiber_length>0.1</optimal_fiber_length>\n"
                                 "<tendon_slack_length>0.2</tendon_slack_length>\n"
                                 "<pennation_angle_at_optimal>0.1</pennation_angle_at_optimal>\n";

static const char sphere[] = "<WrapSphere name=\"ball\"><radius>0.02</radius></WrapSphere>\n";

/* Read a model built from wraps and a muscle (cls, props, points, path
 * wraps) and expect failure with `code`, a message starting "t.osim:LINE:"
 * with LINE that of `at` in the text, and containing `needle`. */
static void expect_osim_error(const char *wraps, const char *cls, const char *props,
                              const char *points, const char *pwraps, int code, const char *at,
                              const char *needle)
{
    char *mus = v4_muscle(cls, props, points, pwraps);
    char *text = v4_model(wraps, mus);
    tlbf_model_desc d;
    tlbf_notes n;
    tlbf_error err;
    int rc = read_osim_text(text, &d, &n, &err);
    if (rc == 0) {
        tlbf_model_desc_free(&d);
        tlbf_notes_free(&n);
        fail_msg("expected an error containing '%s'; the model was read", needle);
    }
    char prefix[64];
    snprintf(prefix, sizeof prefix, "t.osim:%d: ", line_of(text, at));
    if (rc != code || strncmp(err.message, prefix, strlen(prefix)) || !strstr(err.message, needle))
        fail_msg("expected code %d, '%s...%s'; got %d: %s", code, prefix, needle, rc, err.message);
    free(mus);
    free(text);
}

/* ------------------------------------------------- curves from .osim */

/* A 1.9-era model: the class's <defaults> give the active and tendon
 * curves; the muscle gives its own passive curve (it wins over the
 * default one), and a second muscle takes every curve from <defaults>. */
static const char v19_text[] =
    "<OpenSimDocument Version=\"10902\"><Model name=\"v19\">\n"
    "<defaults><Schutte1993Muscle name=\"defaultmuscle\">\n"
    "<max_isometric_force> 546 </max_isometric_force>\n"
    "<active_force_length_curve><natCubicSpline>\n"
    "<x> 0.4 0.7 1.0 1.3 1.6 </x><y> 0 0.6 1 0.6 0 </y>\n"
    "</natCubicSpline></active_force_length_curve>\n"
    "<passive_force_length_curve><natCubicSpline>\n"
    "<x> 1 1.5 2 </x><y> 0 0.5 2 </y>\n"
    "</natCubicSpline></passive_force_length_curve>\n"
    "<tendon_force_length_curve><natCubicSpline>\n"
    "<x> 0 0.01 0.033 </x><y> 0 0.2 1 </y>\n"
    "</natCubicSpline></tendon_force_length_curve>\n"
    "</Schutte1993Muscle></defaults>\n"
    "<ForceSet><objects>\n"
    "<Schutte1993Muscle name=\"own\"><GeometryPath><PathPointSet><objects>\n"
    "<PathPoint><location> 0 0.1 0 </location><body> ground </body></PathPoint>\n"
    "<PathPoint><location> 0 -0.1 0 </location><body> arm </body></PathPoint>\n"
    "</objects></PathPointSet></GeometryPath>\n"
    "<optimal_fiber_length> 0.1 </optimal_fiber_length>\n"
    "<tendon_slack_length> 0.2 </tendon_slack_length>\n"
    "<passive_force_length_curve><SimmSpline>\n"
    "<x> 1 1.2 1.4 1.6 </x><y> 0 0.1 0.4 1 </y>\n"
    "</SimmSpline></passive_force_length_curve>\n"
    "<force_velocity_curve><natCubicSpline>\n"
    "<x> -1 0 1 </x><y> 0 1 1.4 </y>\n"
    "</natCubicSpline></force_velocity_curve>\n"
    "</Schutte1993Muscle>\n"
    "<Schutte1993Muscle name=\"shared\"><GeometryPath><PathPointSet><objects>\n"
    "<PathPoint><location> 0 0.1 0 </location><body> ground </body></PathPoint>\n"
    "<PathPoint><location> 0 -0.1 0 </location><body> arm </body></PathPoint>\n"
    "</objects></PathPointSet></GeometryPath>\n"
    "<optimal_fiber_length> 0.1 </optimal_fiber_length>\n"
    "<tendon_slack_length> 0.2 </tendon_slack_length>\n"
    "</Schutte1993Muscle>\n"
    "</objects></ForceSet>\n"
    "<BodySet><objects>\n"
    "<Body name=\"ground\"><mass> 0 </mass><Joint/></Body>\n"
    "<Body name=\"arm\"><mass> 1 </mass><inertia_xx> 1 </inertia_xx><inertia_yy> 1 </inertia_yy>"
    "<inertia_zz> 1 </inertia_zz>\n"
    "<Joint><CustomJoint name=\"elbow\"><parent_body> ground </parent_body>\n"
    "<CoordinateSet><objects><Coordinate name=\"flex\"><range> -1 2 </range></Coordinate>"
    "</objects></CoordinateSet>\n"
    "<SpatialTransform><TransformAxis name=\"rotation1\"><axis> 0 0 1 </axis>"
    "<coordinates> flex </coordinates></TransformAxis></SpatialTransform>\n"
    "</CustomJoint></Joint></Body>\n"
    "</objects></BodySet>\n"
    "</Model></OpenSimDocument>\n";

static void test_v19_curves(void **state)
{
    (void)state;
    tlbf_model_desc d;
    tlbf_notes n;
    tlbf_error err;
    int rc = read_osim_text(v19_text, &d, &n, &err);
    if (rc) fail_msg("%s", err.message);
    const tlbf_muscle_desc *own = &d.muscles[tlbf_model_find_muscle(&d, "own")];
    const tlbf_muscle_desc *shared = &d.muscles[tlbf_model_find_muscle(&d, "shared")];
    /* every curve named in the text, none as a note */
    assert_int_equal(n.count, 0);
    assert_true(own->has_active_force_length && own->has_passive_force_length &&
                own->has_tendon_force_length && own->has_force_velocity);
    assert_true(shared->has_active_force_length && shared->has_passive_force_length &&
                shared->has_tendon_force_length);
    assert_false(shared->has_force_velocity);
    /* knots: the defaults' active curve in both muscles */
    const double ax[5] = {0.4, 0.7, 1.0, 1.3, 1.6}, ay[5] = {0, 0.6, 1, 0.6, 0};
    for (int k = 0; k < 5; ++k) {
        assert_near(fval(&own->active_force_length, ax[k]), ay[k], 1e-15);
        assert_near(fval(&shared->active_force_length, ax[k]), ay[k], 1e-15);
    }
    /* natCubicSpline is read as OpenSim 4 reads it: a SimmSpline */
    assert_int_equal(own->active_force_length.type, TLBF_FN_SIMM_SPLINE);
    /* the muscle's own passive curve (4 knots), not the default one (3) */
    assert_int_equal(own->passive_force_length.n, 4);
    assert_int_equal(shared->passive_force_length.n, 3);
    assert_near(fval(&own->passive_force_length, 1.4), 0.4, 1e-15);
    assert_near(fval(&shared->passive_force_length, 1.5), 0.5, 1e-15);
    assert_near(fval(&own->tendon_force_length, 0.033), 1.0, 1e-15);
    assert_near(fval(&own->force_velocity, 1.0), 1.4, 1e-15);
    /* max_isometric_force from <defaults> (OpenSim's default-property rule) */
    assert_near(own->max_isometric_force, 546, 0);

    /* the native JSON keeps them: write, read, equal */
    char *json = NULL;
    assert_int_equal(tlbf_model_write_json_string(&d, &json, &err), 0);
    assert_non_null(strstr(json, "\"curves\""));
    assert_non_null(strstr(json, "\"force_velocity\""));
    tlbf_model_desc back;
    rc = tlbf_model_read_json_string(json, "v19.json", NULL, &back, &err);
    if (rc) fail_msg("%s", err.message);
    assert_true(tlbf_model_desc_equal(&d, &back));
    /* and equality sees a curve changed */
    tlbf_muscle_desc *bm = &back.muscles[tlbf_model_find_muscle(&back, "own")];
    bm->has_force_velocity = 0;
    assert_false(tlbf_model_desc_equal(&d, &back));
    /* a copy is equal and owns its curves */
    tlbf_model_desc copy;
    assert_int_equal(tlbf_model_desc_copy(&copy, &d, &err), 0);
    assert_true(tlbf_model_desc_equal(&d, &copy));
    assert_ptr_not_equal(copy.muscles[0].active_force_length.x, d.muscles[0].active_force_length.x);
    free(json);
    tlbf_model_desc_free(&copy);
    tlbf_model_desc_free(&back);
    tlbf_model_desc_free(&d);
    tlbf_notes_free(&n);
}

/* OpenSim 4's Millard curve objects carry parameters: each becomes the
 * parameter "Object.property"; the curves stay the model's own. */
static void test_v4_curve_objects(void **state)
{
    (void)state;
    char props[1024];
    snprintf(
        props, sizeof props,
        "%s<ActiveForceLengthCurve name=\"afl\">\n"
        "<min_norm_active_fiber_length>0.47</min_norm_active_fiber_length>\n"
        "<shallow_ascending_slope>0.8616</shallow_ascending_slope>\n"
        "</ActiveForceLengthCurve>\n"
        "<FiberForceLengthCurve name=\"ffl\">"
        "<strain_at_one_norm_force>0.7</strain_at_one_norm_force>"
        "</FiberForceLengthCurve>\n"
        "<TendonForceLengthCurve name=\"tfl\">"
        "<strain_at_one_norm_force>0.049</strain_at_one_norm_force>"
        "</TendonForceLengthCurve>\n"
        "<ForceVelocityCurve name=\"fv\">"
        "<max_eccentric_velocity_force_multiplier>1.4</max_eccentric_velocity_force_multiplier>"
        "</ForceVelocityCurve>\n"
        "<ForceVelocityInverseCurve name=\"fvi\"/>\n"
        "<comment_text>abc</comment_text>\n",
        good_props);
    char *mus = v4_muscle("Millard2012EquilibriumMuscle", props, NULL, "");
    char *text = v4_model("", mus);
    tlbf_model_desc d;
    tlbf_notes n;
    tlbf_error err;
    int rc = read_osim_text(text, &d, &n, &err);
    if (rc) fail_msg("%s", err.message);
    /* an empty curve object (all defaults) is no loss; text that is no number is */
    assert_int_equal(n.count, 1);
    char want[160];
    snprintf(want, sizeof want,
             "t.osim:%d: <comment_text> of Millard2012EquilibriumMuscle muscles not imported",
             line_of(text, "<comment_text>"));
    assert_true(has_note(&n, want));
    const tlbf_muscle_desc *m = &d.muscles[0];
    assert_near(param(m, "ActiveForceLengthCurve.min_norm_active_fiber_length"), 0.47, 0);
    assert_near(param(m, "ActiveForceLengthCurve.shallow_ascending_slope"), 0.8616, 0);
    assert_near(param(m, "FiberForceLengthCurve.strain_at_one_norm_force"), 0.7, 0);
    assert_near(param(m, "TendonForceLengthCurve.strain_at_one_norm_force"), 0.049, 0);
    assert_near(param(m, "ForceVelocityCurve.max_eccentric_velocity_force_multiplier"), 1.4, 0);
    for (int k = 0; k < TLBF_MUSCLE_CURVE_COUNT; ++k) {
        int has = -1;
        tlbf_muscle_curve_const(m, k, &has);
        assert_int_equal(has, 0);
    }
    free(mus);
    free(text);
    tlbf_model_desc_free(&d);
    tlbf_notes_free(&n);
}

/* Native "curves": read with the function syntax; unknown names and
 * functions of the wrong arity are errors naming the muscle. */
static void test_json_curves(void **state)
{
    (void)state;
    static const char head[] =
        "{\"name\": \"j\", \"bodies\": [{\"name\": \"arm\", \"mass\": 1, \"inertia\": [1, 1, 1, 0, "
        "0, 0]}],\n"
        "\"coordinates\": [{\"name\": \"flex\"}],\n"
        "\"joints\": [{\"name\": \"elbow\", \"type\": \"pin\", \"parent\": \"ground\", \"child\": "
        "\"arm\", \"coordinates\": [\"flex\"]}],\n"
        "\"muscles\": [{\"name\": \"mus\", \"class\": \"%s\", \"max_isometric_force\": 100, "
        "\"optimal_fiber_length\": 0.1, \"tendon_slack_length\": 0.2,\n"
        "\"path_points\": [{\"body\": \"ground\", \"location\": [0, 0.1, 0]}, {\"body\": \"arm\", "
        "\"location\": [0, -0.1, 0]}],\n"
        "\"curves\": %s}]}\n";
    char text[4096];
    snprintf(text, sizeof text, head, "Zajac1989",
             "{\"active_force_length\": {\"type\": \"piecewise_linear\", \"x\": [0.5, 1, 1.5], "
             "\"y\": [0, 1, 0]}}");
    tlbf_model_desc d;
    tlbf_error err;
    int rc = tlbf_model_read_json_string(text, "j.json", NULL, &d, &err);
    if (rc) fail_msg("%s", err.message);
    assert_true(d.muscles[0].has_active_force_length);
    assert_false(d.muscles[0].has_passive_force_length);
    assert_near(fval(&d.muscles[0].active_force_length, 0.75), 0.5, 1e-15);
    tlbf_model_desc_free(&d);

    snprintf(text, sizeof text, head, "Zajac1989",
             "{\"stiffness\": {\"type\": \"constant\", \"value\": 1}}");
    assert_int_equal(tlbf_model_read_json_string(text, "j.json", NULL, &d, &err), TLBF_EINVAL);
    assert_non_null(strstr(err.message, "j.json"));
    assert_non_null(strstr(err.message, "'mus'"));
    assert_non_null(strstr(err.message, "unknown curve 'stiffness' (active_force_length, "));

    snprintf(text, sizeof text, head, "Zajac1989",
             "{\"tendon_force_length\": {\"type\": \"linear\", \"coefficients\": [1, 2, 3]}}");
    assert_int_equal(tlbf_model_read_json_string(text, "j.json", NULL, &d, &err), TLBF_EINVAL);
    assert_non_null(strstr(err.message, "curves: tendon_force_length"));
    assert_non_null(strstr(err.message, "needs 2 coefficients"));

    /* a class tlbf does not model, from the native format too */
    snprintf(text, sizeof text, head, "McKibbenActuator", "{}");
    assert_int_equal(tlbf_model_read_json_string(text, "j.json", NULL, &d, &err),
                     TLBF_EUNSUPPORTED);
    assert_non_null(strstr(err.message,
                           "j.json: muscles[0] 'mus': class 'McKibbenActuator' is "
                           "not modelled by tlbf (supported: Thelen2003Muscle, "));
}

/* ------------------------------------------------------- wrap surfaces */

static void test_wrap_surfaces(void **state)
{
    (void)state;
    static const char wraps[] =
        "<WrapCylinder name=\"cyl\"><radius>0.01</radius><length>0.05</length>"
        "<quadrant>-y</quadrant></WrapCylinder>\n"
        "<WrapEllipsoid name=\"ell\"><dimensions>0.03 0.04 0.05</dimensions>"
        "<quadrant>+Z</quadrant></WrapEllipsoid>\n"
        "<WrapTorus name=\"tor\"><active>false</active><inner_radius>0.01</inner_radius>"
        "<outer_radius>0.03</outer_radius></WrapTorus>\n";
    static const char pwraps[] = "<PathWrap><wrap_object>ell</wrap_object><method>Midpoint</method>"
                                 "<range>1 2</range></PathWrap>\n"
                                 "<PathWrap><wrap_object>cyl</wrap_object></PathWrap>\n"
                                 "<PathWrap><wrap_object>tor</wrap_object><method>axial</method>"
                                 "<range>-1 2</range></PathWrap>\n";
    char *mus = v4_muscle("Thelen2003Muscle", good_props, NULL, pwraps);
    char *text = v4_model(wraps, mus);
    tlbf_model_desc d;
    tlbf_notes n;
    tlbf_error err;
    int rc = read_osim_text(text, &d, &n, &err);
    if (rc) fail_msg("%s", err.message);
    tlbf_wrap_surface s;
    tlbf_path_wrap pw;
    const int cyl = tlbf_model_find_wrap_object(&d, "cyl");
    assert_int_equal(tlbf_wrap_object_surface(&d, cyl, &s, &err), 0);
    assert_int_equal(s.type, TLBF_WRAP_CYLINDER);
    assert_string_equal(s.name, "cyl");
    assert_near(s.radius, 0.01, 0);
    assert_near(s.length, 0.05, 0);
    assert_int_equal(s.quadrant_axis, 1);
    assert_int_equal(s.quadrant_sign, -1);
    assert_int_equal(s.method, TLBF_WRAP_METHOD_HYBRID);
    /* path wrap 0: the ellipsoid, midpoint (case as written), points 1..2 -> 0..1 */
    assert_int_equal(tlbf_path_wrap_surface(&d, 0, 0, &s, &pw, &err), 0);
    assert_int_equal(s.type, TLBF_WRAP_ELLIPSOID);
    assert_int_equal(s.quadrant_axis, 2);
    assert_int_equal(s.quadrant_sign, 1);
    assert_int_equal(s.method, TLBF_WRAP_METHOD_MIDPOINT);
    assert_int_equal(pw.surface, tlbf_model_find_wrap_object(&d, "ell"));
    assert_int_equal(pw.first_point, 0);
    assert_int_equal(pw.last_point, 1);
    assert_near(s.radii[2], 0.05, 0);
    /* path wrap 1: the whole path, OpenSim's default method */
    assert_int_equal(tlbf_path_wrap_surface(&d, 0, 1, &s, &pw, &err), 0);
    assert_int_equal(pw.first_point, -1);
    assert_int_equal(pw.last_point, -1);
    assert_int_equal(s.method, TLBF_WRAP_METHOD_HYBRID);
    /* path wrap 2: an inactive torus is kept (active 0), its range open at the start */
    const int tor = tlbf_model_find_wrap_object(&d, "tor");
    assert_int_equal(d.wrap_objects[tor].active, 0);
    assert_int_equal(tlbf_path_wrap_surface(&d, 0, 2, &s, &pw, &err), 0);
    assert_int_equal(s.type, TLBF_WRAP_TORUS);
    assert_int_equal(s.quadrant_axis, -1);
    assert_int_equal(s.method, TLBF_WRAP_METHOD_AXIAL);
    assert_int_equal(pw.first_point, 0);
    assert_int_equal(pw.last_point, 1);
    assert_near(s.inner_radius, 0.01, 0);
    assert_near(s.outer_radius, 0.03, 0);
    /* the path wrap's own line is kept for messages */
    assert_int_equal(d.muscles[0].wraps[2].loc.line, line_of(text, "<wrap_object>tor"));
    /* bad indices and descriptions */
    assert_int_equal(tlbf_wrap_object_surface(&d, 7, &s, &err), TLBF_EINVAL);
    assert_string_equal(err.message, "wrap surface: wrap object index 7 of 3");
    assert_int_equal(tlbf_path_wrap_surface(&d, 0, 3, &s, &pw, &err), TLBF_EINVAL);
    assert_string_equal(err.message, "muscle 'mus': path wrap index 3 of 3");
    d.wrap_objects[cyl].length = 0;
    assert_int_equal(tlbf_path_wrap_surface(&d, 0, 1, &s, &pw, &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "muscle 'mus': wrap object 'cyl': length 0 must be finite and positive");
    d.wrap_objects[cyl].length = 0.05;
    memcpy(d.wrap_objects[cyl].quadrant, "w", 2);
    assert_int_equal(tlbf_wrap_object_surface(&d, cyl, &s, &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "wrap object 'cyl': quadrant is not all, x, -x, y, -y, z or -z");
    int axis = 5, sign = 5;
    assert_int_equal(tlbf_wrap_quadrant_parse("+x", &axis, &sign), 0);
    assert_int_equal(axis, 0);
    assert_int_equal(sign, 1);
    assert_int_equal(tlbf_wrap_quadrant_parse("xy", &axis, &sign), -1);
    assert_int_equal(tlbf_wrap_method_from_name(""), TLBF_WRAP_METHOD_HYBRID);
    assert_int_equal(tlbf_wrap_method_from_name("geodesic"), -1);
    free(mus);
    free(text);
    tlbf_model_desc_free(&d);
    tlbf_notes_free(&n);
}

/* OpenSim 4 lets any physical frame hold wrap objects: one on a joint's
 * offset frame lands on that frame's body, its frame composed with the
 * offset (a pure translation here: the sum). */
static void test_wraps_on_offset_frame(void **state)
{
    (void)state;
    static const char text[] =
        "<OpenSimDocument Version=\"40000\"><Model name=\"m\">\n"
        "<Ground name=\"ground\"/>\n"
        "<BodySet><objects><Body name=\"b\"><mass>1</mass><inertia>1 1 1 0 0 0</inertia>"
        "</Body></objects></BodySet>\n"
        "<JointSet><objects><PinJoint name=\"j\">"
        "<socket_parent_frame>/ground</socket_parent_frame>\n"
        "<socket_child_frame>b_offset</socket_child_frame><coordinates>"
        "<Coordinate name=\"q\"/></coordinates>\n"
        "<frames><PhysicalOffsetFrame name=\"b_offset\"><socket_parent>/bodyset/b</socket_parent>"
        "<translation>0.1 0.2 0.3</translation>\n"
        "<WrapObjectSet><objects><WrapSphere name=\"s\"><translation>0.01 0.02 0.03</translation>"
        "<radius>0.05</radius></WrapSphere></objects></WrapObjectSet>\n"
        "</PhysicalOffsetFrame></frames></PinJoint></objects></JointSet>\n"
        "</Model></OpenSimDocument>\n";
    tlbf_model_desc d;
    tlbf_notes n;
    tlbf_error err;
    int rc = read_osim_text(text, &d, &n, &err);
    if (rc) fail_msg("%s", err.message);
    assert_int_equal(n.count, 0);
    assert_int_equal(d.n_wrap_objects, 1);
    assert_int_equal(d.wrap_objects[0].body, tlbf_model_find_body(&d, "b"));
    const double want[3] = {0.11, 0.22, 0.33};
    for (int k = 0; k < 3; ++k)
        assert_near(d.wrap_objects[0].frame.translation[k], want[k], 1e-16);
    assert_int_equal(d.wrap_objects[0].loc.line, line_of(text, "<WrapSphere"));
    tlbf_model_desc_free(&d);
    tlbf_notes_free(&n);
}

/* ------------------------------------------------------------ bad input */

static void test_bad_wrap_sizes(void **state)
{
    (void)state;
    static const char *const cases[][3] = {
        {"<WrapSphere name=\"w\"><radius>0</radius></WrapSphere>\n",
         "wrap_objects[0] 'w': radius 0 must be finite and positive"},
        {"<WrapCylinder name=\"w\"><radius>0.01</radius><length>-0.1</length></WrapCylinder>\n",
         "wrap_objects[0] 'w': length -0.1 must be finite and positive"},
        {"<WrapEllipsoid name=\"w\"><dimensions>0.01 0 0.02</dimensions></WrapEllipsoid>\n",
         "wrap_objects[0] 'w': radii[1] 0 must be finite and positive"},
        {"<WrapTorus name=\"w\"><inner_radius>-0.01</inner_radius>"
         "<outer_radius>0.03</outer_radius></WrapTorus>\n",
         "wrap_objects[0] 'w': inner_radius -0.01 must be finite and positive"},
        {"<WrapTorus name=\"w\"><inner_radius>0.03</inner_radius>"
         "<outer_radius>0.03</outer_radius></WrapTorus>\n",
         "wrap_objects[0] 'w': outer_radius 0.03 must exceed inner_radius 0.03"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i)
        expect_osim_error(cases[i][0], "Thelen2003Muscle", good_props, NULL, "", TLBF_ENUMERIC,
                          "name=\"w\"", cases[i][1]);
}

static void test_bad_muscle_numbers(void **state)
{
    (void)state;
    static const char *const cases[][2] = {
        {"<max_isometric_force>300</max_isometric_force>\n"
         "<optimal_fiber_length>0</optimal_fiber_length>\n"
         "<tendon_slack_length>0.2</tendon_slack_length>\n",
         "muscles[0] 'mus': optimal_fiber_length 0 must be > 0"},
        {"<max_isometric_force>300</max_isometric_force>\n"
         "<optimal_fiber_length>-0.1</optimal_fiber_length>\n"
         "<tendon_slack_length>0.2</tendon_slack_length>\n",
         "muscles[0] 'mus': optimal_fiber_length -0.1 must be > 0"},
        {"<max_isometric_force>300</max_isometric_force>\n"
         "<optimal_fiber_length>0.1</optimal_fiber_length>\n"
         "<tendon_slack_length>-0.2</tendon_slack_length>\n",
         "muscles[0] 'mus': tendon_slack_length -0.2 must be >= 0"},
        {"<max_isometric_force>-300</max_isometric_force>\n"
         "<optimal_fiber_length>0.1</optimal_fiber_length>\n"
         "<tendon_slack_length>0.2</tendon_slack_length>\n",
         "muscles[0] 'mus': max_isometric_force -300 must be >= 0"},
        {"<max_isometric_force>300</max_isometric_force>\n"
         "<optimal_fiber_length>0.1</optimal_fiber_length>\n"
         "<tendon_slack_length>0.2</tendon_slack_length>\n"
         "<pennation_angle_at_optimal>1.5707963267948966</pennation_angle_at_optimal>\n",
         "muscles[0] 'mus': pennation_angle 1.5708 must be in [0, pi/2)"},
        {"<max_isometric_force>300</max_isometric_force>\n"
         "<optimal_fiber_length>0.1</optimal_fiber_length>\n"
         "<tendon_slack_length>0.2</tendon_slack_length>\n"
         "<pennation_angle_at_optimal>-0.1</pennation_angle_at_optimal>\n",
         "muscles[0] 'mus': pennation_angle -0.1 must be in [0, pi/2)"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i)
        expect_osim_error("", "Thelen2003Muscle", cases[i][0], NULL, "", TLBF_ENUMERIC,
                          "<Thelen2003Muscle", cases[i][1]);
    /* NaN is not a number of the file format: refused where it is written */
    expect_osim_error("", "Thelen2003Muscle",
                      "<max_isometric_force>300</max_isometric_force>\n"
                      "<optimal_fiber_length>NaN</optimal_fiber_length>\n"
                      "<tendon_slack_length>0.2</tendon_slack_length>\n",
                      NULL, "", TLBF_EPARSE, "<optimal_fiber_length>NaN", "optimal_fiber_length");
}

/* NaN and Inf in a description built in memory (the API, or a reader of
 * another format): validation names the field. */
static void test_nan_in_description(void **state)
{
    (void)state;
    char *mus = v4_muscle("Thelen2003Muscle", good_props, NULL, "");
    char *text = v4_model("", mus);
    tlbf_model_desc d;
    tlbf_notes n;
    tlbf_error err;
    int rc = read_osim_text(text, &d, &n, &err);
    if (rc) fail_msg("%s", err.message);
    const int line = line_of(text, "<Thelen2003Muscle");
    char want[256];
    d.muscles[0].tendon_slack_length = NAN;
    assert_int_equal(tlbf_model_desc_validate_ex(&d, TLBF_VALIDATE_KINEMATIC, &err), TLBF_ENUMERIC);
    snprintf(want, sizeof want,
             "t.osim:%d: muscles[0] 'mus': tendon_slack_length is not finite (nan)", line);
    assert_string_equal(err.message, want);
    d.muscles[0].tendon_slack_length = 0.2;
    d.muscles[0].max_contraction_velocity = INFINITY;
    assert_int_equal(tlbf_model_desc_validate_ex(&d, TLBF_VALIDATE_KINEMATIC, &err), TLBF_ENUMERIC);
    assert_non_null(strstr(err.message, "max_contraction_velocity is not finite (inf)"));
    d.muscles[0].max_contraction_velocity = 10;
    /* a curve that was never prepared */
    tlbf_function *f = &d.muscles[0].active_force_length;
    f->type = TLBF_FN_PIECEWISE_LINEAR;
    f->n_args = 1;
    f->n = 2;
    f->scale = 1;
    f->x = malloc(2 * sizeof *f->x);
    f->y = malloc(2 * sizeof *f->y);
    f->x[0] = 0, f->x[1] = NAN, f->y[0] = 0, f->y[1] = 1;
    d.muscles[0].has_active_force_length = 1;
    assert_int_equal(tlbf_model_desc_validate_ex(&d, TLBF_VALIDATE_KINEMATIC, &err), TLBF_ENUMERIC);
    snprintf(want, sizeof want, "t.osim:%d: muscles[0] 'mus': curve active_force_length: ", line);
    assert_int_equal(strncmp(err.message, want, strlen(want)), 0);
    free(mus);
    free(text);
    tlbf_model_desc_free(&d);
    tlbf_notes_free(&n);
}

static void test_bad_paths(void **state)
{
    (void)state;
    static const char one_point[] =
        "<PathPoint name=\"p1\"><socket_parent_frame>/ground</socket_parent_frame>"
        "<location>0 0.2 0</location></PathPoint>\n";
    expect_osim_error("", "Thelen2003Muscle", good_props, one_point, "", TLBF_EINVAL,
                      "<PathPointSet>", "muscle 'mus': a path needs at least 2 points, has 1");
    static const char missing_body[] =
        "<PathPoint name=\"p1\"><socket_parent_frame>/ground</socket_parent_frame>"
        "<location>0 0.2 0</location></PathPoint>\n"
        "<PathPoint name=\"p2\"><body>forearm</body><location>0 0 0</location></PathPoint>\n";
    expect_osim_error("", "Thelen2003Muscle", good_props, missing_body, "", TLBF_EINVAL,
                      "<body>forearm", "muscle 'mus': PathPoint 'p2': body 'forearm' not found");
    char pts[1024];
    snprintf(pts, sizeof pts,
             "%s<ConditionalPathPoint name=\"c\"><socket_parent_frame>/bodyset/b"
             "</socket_parent_frame><location>0 0 0</location>"
             "<socket_coordinate>/jointset/j/nosuch</socket_coordinate><range>0 1</range>"
             "</ConditionalPathPoint>\n",
             one_point);
    expect_osim_error("", "Thelen2003Muscle", good_props, pts, "", TLBF_EINVAL,
                      "<ConditionalPathPoint", "coordinate '/jointset/j/nosuch' not found");
    snprintf(pts, sizeof pts,
             "%s<ConditionalPathPoint name=\"c\"><socket_parent_frame>/bodyset/b"
             "</socket_parent_frame><location>0 0 0</location>"
             "<socket_coordinate>/jointset/j/q</socket_coordinate><range>1 0</range>"
             "</ConditionalPathPoint>\n",
             one_point);
    expect_osim_error("", "Thelen2003Muscle", good_props, pts, "", TLBF_EINVAL,
                      "<ConditionalPathPoint",
                      "muscles[0] 'mus': path_points[1] 'c': range [1, 0] is not finite with min "
                      "<= max");
    snprintf(pts, sizeof pts,
             "%s<MovingPathPoint name=\"mv\"><socket_parent_frame>/bodyset/b"
             "</socket_parent_frame>"
             "<SimmSpline name=\"x_location\"><x>0 1</x><y>0 0.1</y></SimmSpline>"
             "<socket_x_coordinate>/jointset/j/nosuch</socket_x_coordinate>"
             "</MovingPathPoint>\n",
             one_point);
    expect_osim_error("", "Thelen2003Muscle", good_props, pts, "", TLBF_EINVAL, "<MovingPathPoint",
                      "coordinate '/jointset/j/nosuch' not found");
    snprintf(pts, sizeof pts,
             "%s<MovingPathPoint name=\"mv\"><socket_parent_frame>/bodyset/b"
             "</socket_parent_frame>"
             "<SimmSpline name=\"x_location\"><x>0 1</x><y>0 0.1</y></SimmSpline>"
             "</MovingPathPoint>\n",
             one_point);
    expect_osim_error("", "Thelen2003Muscle", good_props, pts, "", TLBF_EINVAL, "<MovingPathPoint",
                      "muscle 'mus': MovingPathPoint 'mv': x_location is a function but no "
                      "x_coordinate names its coordinate");
}

static void test_bad_path_wraps(void **state)
{
    (void)state;
    expect_osim_error(sphere, "Thelen2003Muscle", good_props, NULL,
                      "<PathWrap><wrap_object>nosuch</wrap_object></PathWrap>\n", TLBF_EINVAL,
                      "<PathWrap>",
                      "muscle 'mus': PathWrap names wrap object 'nosuch', which the model does "
                      "not have");
    expect_osim_error(sphere, "Thelen2003Muscle", good_props, NULL,
                      "<PathWrap><wrap_object>ball</wrap_object><range>1 3</range></PathWrap>\n",
                      TLBF_EINVAL, "<PathWrap>",
                      "muscle 'mus': wrap range 1 3 is not -1 -1 or a range of its 2 points");
    expect_osim_error(sphere, "Thelen2003Muscle", good_props, NULL,
                      "<PathWrap><wrap_object>ball</wrap_object><range>2 1</range></PathWrap>\n",
                      TLBF_EINVAL, "<PathWrap>",
                      "muscles[0] 'mus': path_wraps[0]: range 2 1 is decreasing");
    expect_osim_error(sphere, "Thelen2003Muscle", good_props, NULL,
                      "<PathWrap><wrap_object>ball</wrap_object><method>geodesic</method>"
                      "</PathWrap>\n",
                      TLBF_EINVAL, "<PathWrap>",
                      "muscle 'mus': wrap method 'geodesic' is not hybrid, midpoint or axial");
}

/* A muscle class tlbf does not model is an error; a passive path force
 * (a ligament) is not a muscle and becomes a note. */
static void test_unmodelled_classes(void **state)
{
    (void)state;
    expect_osim_error("", "McKibbenActuator", good_props, NULL, "", TLBF_EUNSUPPORTED,
                      "<McKibbenActuator",
                      "muscle 'mus': class 'McKibbenActuator' is not modelled by tlbf (supported: "
                      "Thelen2003Muscle, Thelen2003Muscle_Deprecated, Schutte1993Muscle, "
                      "Schutte1993Muscle_Deprecated, "
                      "Millard2012EquilibriumMuscle, Zajac1989, PathActuator)");
    expect_osim_error("", "DeGrooteFregly2016Muscle", good_props, NULL, "", TLBF_EUNSUPPORTED,
                      "<DeGrooteFregly2016Muscle",
                      "class 'DeGrooteFregly2016Muscle' is not modelled by tlbf");
    char *lig = v4_muscle("Ligament", "<resting_length>0.3</resting_length>\n", NULL, "");
    char *text = v4_model("", lig);
    tlbf_model_desc d;
    tlbf_notes n;
    tlbf_error err;
    int rc = read_osim_text(text, &d, &n, &err);
    if (rc) fail_msg("%s", err.message);
    assert_int_equal(d.n_muscles, 0);
    char want[128];
    snprintf(want, sizeof want, "t.osim:%d: <Ligament> ignored (a passive path force",
             line_of(text, "<Ligament"));
    assert_true(has_note(&n, want));
    free(lig);
    free(text);
    tlbf_model_desc_free(&d);
    tlbf_notes_free(&n);
}

/* ---------------------------------------------- the published models */

/* Holzbaur 2005: every muscle carries the three spline curves of the
 * Schutte1993Muscle <defaults> (upper_limb.osim lines 11-28; knots from the
 * file's text); every wrap object and path wrap becomes an engine surface,
 * the inactive ones kept. Written to JSON and read back, equal. */
static void test_holzbaur_curves(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(path, "holzbaur2005_upper_limb/upper_limb.osim");
    tlbf_model_desc d;
    tlbf_notes n = {0};
    tlbf_error err;
    int rc = tlbf_model_read_osim(path, NULL, &d, &n, &err);
    if (rc) fail_msg("%s", err.message);
    /* (x, y) knots of the three curves, as the file writes them */
    const double act[][2] = {
        {0.52725, 0.226667}, {0.71875, 0.856667}, {1.045, 0.993333}, {1.43875, 0.246667}};
    const double pas[][2] = {{1.25, 0.035}, {1.55, 0.55}, {1.75, 2.0}};
    const double ten[][2] = {{0.00131, 0.0108}, {0.0103, 0.161}, {0.0123, 0.227}};
    assert_true(d.n_muscles == 50);
    for (int i = 0; i < d.n_muscles; ++i) {
        const tlbf_muscle_desc *m = &d.muscles[i];
        assert_true(m->has_active_force_length && m->has_passive_force_length &&
                    m->has_tendon_force_length);
        assert_int_equal(m->active_force_length.n, 17);
        for (int k = 0; k < 4; ++k)
            assert_near(fval(&m->active_force_length, act[k][0]), act[k][1], 1e-12);
        for (int k = 0; k < 3; ++k) {
            assert_near(fval(&m->passive_force_length, pas[k][0]), pas[k][1], 1e-12);
            assert_near(fval(&m->tendon_force_length, ten[k][0]), ten[k][1], 1e-12);
        }
    }
    /* wrap objects: 52 (grep -c '<Wrap[A-Z][a-z]* '), 3 inactive and kept
     * (grep -c '<active> false'); quadrants as tallied by
     * grep -h '<quadrant>' | sort | uniq -c: -x 6, -y 3, -z 6, x 9, y 1, z 3 */
    assert_int_equal(d.n_wrap_objects, 52);
    int inactive = 0, tally[3][2] = {{0}};
    for (int w = 0; w < d.n_wrap_objects; ++w) {
        tlbf_wrap_surface s;
        rc = tlbf_wrap_object_surface(&d, w, &s, &err);
        if (rc) fail_msg("%s", err.message);
        inactive += !d.wrap_objects[w].active;
        if (s.quadrant_axis >= 0) ++tally[s.quadrant_axis][s.quadrant_sign > 0];
    }
    assert_int_equal(inactive, 3);
    const int want[3][2] = {{6, 9}, {3, 1}, {6, 3}};
    for (int a = 0; a < 3; ++a)
        for (int k = 0; k < 2; ++k)
            assert_int_equal(tally[a][k], want[a][k]);
    /* 91 PathWraps (grep -c '<PathWrap>'), all hybrid (39 say so, the rest
     * default); DELT1's second wraps points 2..3 (0-based 1..2) */
    int n_wraps = 0;
    for (int i = 0; i < d.n_muscles; ++i)
        for (int k = 0; k < d.muscles[i].n_wraps; ++k, ++n_wraps) {
            tlbf_wrap_surface s;
            tlbf_path_wrap pw;
            rc = tlbf_path_wrap_surface(&d, i, k, &s, &pw, &err);
            if (rc) fail_msg("%s", err.message);
            assert_int_equal(s.method, TLBF_WRAP_METHOD_HYBRID);
        }
    assert_int_equal(n_wraps, 91);
    tlbf_path_wrap pw;
    tlbf_wrap_surface s;
    assert_int_equal(
        tlbf_path_wrap_surface(&d, tlbf_model_find_muscle(&d, "DELT1"), 1, &s, &pw, &err), 0);
    assert_string_equal(s.name, "DELT1hh");
    assert_int_equal(pw.first_point, 1);
    assert_int_equal(pw.last_point, 2);

    char *json = NULL;
    assert_int_equal(tlbf_model_write_json_string(&d, &json, &err), 0);
    tlbf_model_desc back;
    rc = tlbf_model_read_json_string(json, "upper_limb.json", NULL, &back, &err);
    if (rc) fail_msg("%s", err.message);
    assert_true(tlbf_model_desc_equal(&d, &back));
    free(json);
    tlbf_model_desc_free(&back);
    tlbf_model_desc_free(&d);
    tlbf_notes_free(&n);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_v19_curves),
        cmocka_unit_test(test_v4_curve_objects),
        cmocka_unit_test(test_json_curves),
        cmocka_unit_test(test_wrap_surfaces),
        cmocka_unit_test(test_wraps_on_offset_frame),
        cmocka_unit_test(test_bad_wrap_sizes),
        cmocka_unit_test(test_bad_muscle_numbers),
        cmocka_unit_test(test_nan_in_description),
        cmocka_unit_test(test_bad_paths),
        cmocka_unit_test(test_bad_path_wraps),
        cmocka_unit_test(test_unmodelled_classes),
    };
    const struct CMUnitTest reference[] = {
        cmocka_unit_test(test_holzbaur_curves),
    };
    return tlbf_test_main(argc, argv, tests, reference, NULL, NULL);
}
