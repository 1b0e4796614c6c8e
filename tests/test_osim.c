/* test_osim.c - the OpenSim .osim reader (core/model/osim_reader.c) and
 * `tlbf convert`.
 *
 * References are independent of the reader: counts come from grep over the
 * files (the command is given beside each number), numbers from the files'
 * text and from ../shared/data/NOTES-upper-limb.md, frame compositions from
 * rotation-matrix products, function values from the closed forms of the
 * splines the files define (2-knot splines are straight lines). */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"

#include "tlbf_model.h"
#include "tlbf_dynamics.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* ----------------------------------------------------------- helpers */

static void read_ok(const char *path, const tlbf_osim_options *opt, tlbf_model_desc *d,
                    tlbf_notes *n)
{
    tlbf_error err;
    tlbf_error_clear(&err);
    int rc = tlbf_model_read_osim(path, opt, d, n, &err);
    if (rc) print_message("read %s: %s\n", path, err.message);
    assert_int_equal(rc, 0);
}

static int has_note(const tlbf_notes *n, const char *a, const char *b)
{
    for (int i = 0; i < n->count; ++i)
        if (strstr(n->lines[i], a) && (!b || strstr(n->lines[i], b))) return 1;
    return 0;
}

static const tlbf_joint_desc *joint(const tlbf_model_desc *d, const char *name)
{
    int j = tlbf_model_find_joint(d, name);
    assert_true(j >= 0);
    return &d->joints[j];
}

static const tlbf_coupling_desc *coupling(const tlbf_model_desc *d, const char *dependent)
{
    int q = tlbf_model_find_coordinate(d, dependent);
    assert_true(q >= 0);
    for (int i = 0; i < d->n_couplings; ++i)
        if (d->couplings[i].dependent == q) return &d->couplings[i];
    fail_msg("no coupling for %s", dependent);
    return NULL;
}

static const tlbf_muscle_desc *muscle(const tlbf_model_desc *d, const char *name)
{
    int m = tlbf_model_find_muscle(d, name);
    assert_true(m >= 0);
    return &d->muscles[m];
}

static double param(const tlbf_muscle_desc *m, const char *name)
{
    for (int i = 0; i < m->n_params; ++i)
        if (!strcmp(m->params[i].name, name)) return m->params[i].value;
    fail_msg("muscle %s has no parameter %s", m->name, name);
    return NAN;
}

static void assert_vec(const double *a, const double *b, int n, double tol)
{
    for (int i = 0; i < n; ++i) {
        if (!(fabs(a[i] - b[i]) <= tol))
            fail_msg("component %d: %.17g vs %.17g (tol %g)", i, a[i], b[i], tol);
    }
}

static double fval(const tlbf_function *f, double x)
{
    return tlbf_function_value(f, &x);
}

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

/* ------------------------------------------------------------ arm26 */

static void test_arm26(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(path, "arm26/arm26.osim");
    tlbf_model_desc d;
    tlbf_notes n;
    read_ok(path, NULL, &d, &n);
    /* grep -c '<Body name' = 3, plus the ground */
    assert_int_equal(d.n_bodies, 4);
    /* WeldJoint offset + CustomJoint r_shoulder, r_elbow */
    assert_int_equal(d.n_joints, 3);
    assert_int_equal(d.n_coords, 2);       /* grep -c '<Coordinate name' */
    assert_int_equal(d.n_muscles, 6);      /* grep -c '<Thelen2003Muscle' */
    assert_int_equal(d.n_wrap_objects, 4); /* grep -c '<Wrap[CE][a-z]* name' */
    assert_int_equal(d.n_meshes, 36);      /* grep -c '<mesh_file>' */
    assert_int_equal(d.n_couplings, 0);
    assert_string_equal(d.name, "arm26");
    assert_near(d.gravity[1], -9.8066, 1e-12);

    /* base welded to the ground at y = 0.8 */
    const tlbf_joint_desc *w = joint(&d, "offset");
    assert_int_equal(w->type, TLBF_JOINT_WELD);
    assert_int_equal(w->parent, 0);
    assert_int_equal(w->child, tlbf_model_find_body(&d, "base"));
    assert_near(w->in_parent.translation[1], 0.8, 1e-15);

    /* NOTES section 7: r_elbow at humerus (0.0061, -0.2904, -0.0123), axis (0.0494 0.0366 0.99811) */
    const tlbf_joint_desc *e = joint(&d, "r_elbow");
    assert_int_equal(e->type, TLBF_JOINT_CUSTOM);
    assert_int_equal(e->parent, tlbf_model_find_body(&d, "r_humerus"));
    assert_int_equal(e->child, tlbf_model_find_body(&d, "r_ulna_radius_hand"));
    assert_vec(e->in_parent.translation, (double[]){0.0061, -0.2904, -0.0123}, 3, 1e-15);
    assert_vec(e->axes[0].axis, (double[]){0.0494, 0.0366, 0.99811}, 3, 1e-5);
    assert_int_equal(e->axes[0].n_coords, 1);
    assert_int_equal(e->axes[0].coords[0], tlbf_model_find_coordinate(&d, "r_elbow_flex"));
    assert_near(fval(&e->axes[0].function, 1.3), 1.3, 1e-15); /* LinearFunction 1 0 */
    for (int k = 1; k < 6; ++k) {
        assert_int_equal(e->axes[k].n_coords, 0);
        assert_near(fval(&e->axes[k].function, 0.0), 0.0, 0.0);
    }
    const tlbf_joint_desc *s = joint(&d, "r_shoulder");
    assert_vec(s->in_parent.translation, (double[]){-0.017545, -0.007, 0.17}, 3, 1e-15);
    assert_vec(s->axes[0].axis, (double[]){-0.05890, 0.0023, 0.99826}, 3, 1e-5);

    const tlbf_coordinate_desc *q = &d.coords[tlbf_model_find_coordinate(&d, "r_elbow_flex")];
    assert_int_equal(q->motion, TLBF_MOTION_ROTATIONAL);
    assert_near(q->range[0], 0.0, 0.0);
    assert_near(q->range[1], 2.26892803, 1e-12);
    assert_int_equal(q->joint, tlbf_model_find_joint(&d, "r_elbow"));

    const tlbf_body_desc *h = &d.bodies[tlbf_model_find_body(&d, "r_humerus")];
    assert_near(h->mass, 1.864572, 1e-15);
    assert_vec(h->mass_center, (double[]){0, -0.180496, 0}, 3, 1e-15);
    assert_vec(h->inertia, (double[]){0.01481, 0.004551, 0.013193, 0, 0, 0}, 6, 1e-15);

    /* NOTES section 7: F0, l_opt, l_ts, pennation */
    static const struct {
        const char *n;
        double f0, lo, lt, pen;
    } ref[6] = {
        {"TRIlong", 798.52, 0.134, 0.143, 0.20944}, {"TRIlat", 624.3, 0.1138, 0.098, 0.15708},
        {"TRImed", 624.3, 0.1138, 0.0908, 0.15708}, {"BIClong", 624.3, 0.1157, 0.2723, 0},
        {"BICshort", 435.56, 0.1321, 0.1923, 0},    {"BRA", 987.26, 0.0858, 0.0535, 0}};
    for (int i = 0; i < 6; ++i) {
        const tlbf_muscle_desc *m = muscle(&d, ref[i].n);
        assert_string_equal(m->class_name, "Thelen2003Muscle");
        assert_near(m->max_isometric_force, ref[i].f0, 1e-12);
        assert_near(m->optimal_fiber_length, ref[i].lo, 1e-12);
        assert_near(m->tendon_slack_length, ref[i].lt, 1e-12);
        assert_near(m->pennation_angle, ref[i].pen, 1e-5);
        assert_near(m->max_contraction_velocity, 10.0, 0.0);
        assert_near(param(m, "FmaxTendonStrain"), 0.033, 1e-15);
        assert_near(param(m, "deactivation_time_constant"), 0.04, 1e-15);
    }
    /* BIClong: 9 points, wraps BIClonghh (hybrid) over points 2..3 */
    const tlbf_muscle_desc *b = muscle(&d, "BIClong");
    assert_int_equal(b->n_points, 9);
    assert_int_equal(b->points[0].body, tlbf_model_find_body(&d, "base"));
    assert_vec(b->points[0].location, (double[]){-0.039235, 0.00347, 0.14795}, 3, 1e-15);
    assert_int_equal(b->n_wraps, 1);
    assert_string_equal(d.wrap_objects[b->wraps[0].wrap_object].name, "BIClonghh");
    assert_string_equal(b->wraps[0].method, "hybrid");
    assert_int_equal(b->wraps[0].range[0], 2);
    assert_int_equal(b->wraps[0].range[1], 3);
    /* TRI: cylinder r 0.016 L 0.05 on the humerus, quadrant all */
    const tlbf_wrap_object_desc *tri = &d.wrap_objects[tlbf_model_find_wrap_object(&d, "TRI")];
    assert_int_equal(tri->type, TLBF_WRAP_CYLINDER);
    assert_int_equal(tri->body, tlbf_model_find_body(&d, "r_humerus"));
    assert_near(tri->radius, 0.016, 0);
    assert_near(tri->length, 0.05, 1e-17);
    assert_string_equal(tri->quadrant, "all");
    assert_vec(tri->frame.translation, (double[]){0.0028, -0.2919, -0.0069}, 3, 1e-15);
    /* the 3 markers: one note, at the <MarkerSet> line (grep -n '<MarkerSet' = 1555) */
    assert_true(has_note(&n, "arm26.osim:1555: <MarkerSet> ignored", "markers"));
    assert_int_equal(n.count, 1);
    tlbf_error err;
    assert_int_equal(tlbf_model_desc_validate(&d, &err), 0);
    tlbf_notes_free(&n);
    tlbf_model_desc_free(&d);
}

/* --------------------------------------------------------------- MoBL */

static void test_mobl(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(path, "mobl2016_ideal_muscles/mobl_2016_ideal_muscles.osim");
    tlbf_model_desc d;
    tlbf_notes n;
    read_ok(path, NULL, &d, &n);
    assert_int_equal(d.n_bodies, 12);       /* grep -c '<Body name' (ground included) */
    assert_int_equal(d.n_joints, 11);       /* grep -c '<CustomJoint' */
    assert_int_equal(d.n_coords, 20);       /* grep -c '<Coordinate name' */
    assert_int_equal(d.n_couplings, 13);    /* grep -c '<CoordinateCouplerConstraint' */
    assert_int_equal(d.n_muscles, 47);      /* grep -c '<PathActuator' */
    assert_int_equal(d.n_wrap_objects, 84); /* 48 cylinders, 21 ellipsoids, 11 tori, 4 spheres */
    assert_int_equal(d.n_meshes, 33);       /* grep -c '<geometry_file>' */
    /* NOTES section 8: humerus 1.99757 kg, COM, inertia */
    const tlbf_body_desc *h = &d.bodies[tlbf_model_find_body(&d, "humerus")];
    assert_near(h->mass, 1.99757, 1e-15);
    assert_vec(h->mass_center, (double[]){0.018064, -0.140141, -0.012746}, 3, 1e-15);
    assert_vec(h->inertia,
               (double[]){0.01227763, 0.00255133, 0.01257888, -3.4741e-4, -2.325e-4, 1.2293e-3}, 6,
               1e-15);
    /* clavicle's parent is the ground */
    assert_int_equal(joint(&d, "sternoclavicular")->parent, 0);
    /* NOTES section 3 slopes (SimmSplines through (0,0): straight lines) */
    static const struct {
        const char *dep;
        double slope;
    } cpl[] = {{"sternoclavicular_r2", -0.2420}, {"sternoclavicular_r3", 0.1025},
               {"acromioclavicular_r1", 0.1780}, {"acromioclavicular_r2", -0.0490},
               {"acromioclavicular_r3", 0.3960}, {"unrotscap_r2", 0.2420},
               {"unrotscap_r3", -0.1025},        {"unrothum_r1", -0.1780},
               {"unrothum_r2", 0.0490},          {"unrothum_r3", -0.3960}};
    const int elv = tlbf_model_find_coordinate(&d, "shoulder_elv");
    for (size_t i = 0; i < sizeof cpl / sizeof cpl[0]; ++i) {
        const tlbf_coupling_desc *k = coupling(&d, cpl[i].dep);
        assert_int_equal(k->n_independent, 1);
        assert_int_equal(k->independent[0], elv);
        assert_int_equal(k->function.type, TLBF_FN_SIMM_SPLINE);
        for (double x = 0.25; x < 3.0; x += 0.9)
            assert_near(fval(&k->function, x), cpl[i].slope * x, 5e-4 * x);
    }
    const tlbf_coupling_desc *k8 = coupling(&d, "shoulder1_r2");
    assert_int_equal(k8->independent[0], tlbf_model_find_coordinate(&d, "elv_angle"));
    assert_near(fval(&k8->function, 0.7), -0.7, 1e-5);
    /* DELT1: optimal_force 1218.9 (NOTES section 8) */
    const tlbf_muscle_desc *m = muscle(&d, "DELT1");
    assert_string_equal(m->class_name, "PathActuator");
    assert_near(m->max_isometric_force, 1218.9, 1e-12);
    assert_int_equal(m->n_points, 4);
    assert_int_equal(m->n_wraps, 2);
    /* PECM1's second point moves with shoulder_elv: piecewise linear
     * (0, 0.01615) - (3.14159, 0.02205) in x */
    const tlbf_muscle_desc *p = muscle(&d, "PECM1");
    const tlbf_path_point_desc *pp = &p->points[1];
    assert_int_equal(pp->type, TLBF_POINT_MOVING);
    assert_int_equal(pp->body, tlbf_model_find_body(&d, "humerus"));
    for (int a = 0; a < 3; ++a)
        assert_int_equal(pp->moving_coordinate[a], elv);
    assert_near(fval(&pp->moving_function[0], 3.14159 / 2), (0.01615 + 0.02205) / 2, 1e-15);
    assert_near(fval(&pp->moving_function[1], 3.14159), -0.01975, 1e-15);
    /* BRA's two conditional points: elbow_flexion in 0..0.813149 */
    const tlbf_muscle_desc *bra = muscle(&d, "BRA");
    assert_int_equal(bra->points[1].type, TLBF_POINT_CONDITIONAL);
    assert_int_equal(bra->points[1].coordinate, tlbf_model_find_coordinate(&d, "elbow_flexion"));
    assert_vec(bra->points[1].range, (double[]){0, 0.813149}, 2, 0);
    /* 14 CoordinateLimitForces: one note with the count, and the markers */
    assert_true(has_note(&n, "<CoordinateLimitForce> ignored", "[14 such elements]"));
    assert_true(has_note(&n, "<MarkerSet> ignored", NULL));
    /* The clavicle's and scapula's inertias as printed violate the triangle
     * inequality (principal moments 1.35e-5 + 2.31e-4 < 2.98e-4); the reader
     * negates their products (the opposite sign convention), says so, and
     * keeps the moments as written. */
    assert_true(has_note(&n, "body 'clavicle': inertia as written is not physical",
                         "products of inertia were negated"));
    assert_true(has_note(&n, "body 'scapula': inertia as written is not physical", NULL));
    /* elbow_flexion's default -2e-8 lies outside its range [0, 2.27] by
     * rounding: clamped to 0, with a note */
    assert_true(has_note(&n, "coordinate 'elbow_flexion': default_value -1.99870688474894e-08",
                         "clamped to 0"));
    assert_int_equal(n.count, 5);
    const tlbf_body_desc *cl = &d.bodies[tlbf_model_find_body(&d, "clavicle")];
    assert_vec(cl->inertia,
               ((double[]){2.4259e-4, 2.5526e-4, 4.442e-5, 1.898e-5, 6.994e-5, -5.371e-5}), 6, 0);
    double lam[3];
    assert_int_equal(tlbf_inertia_check(cl->inertia, lam), 0);
    const double printed[6] = {2.4259e-4, 2.5526e-4, 4.442e-5, -1.898e-5, -6.994e-5, 5.371e-5};
    assert_int_equal(tlbf_inertia_check(printed, lam), 2);
    tlbf_notes_free(&n);
    tlbf_model_desc_free(&d);
}

/* ------------------------------------------------------- Holzbaur 2005 */

static void test_upper_limb(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(path, "holzbaur2005_upper_limb/upper_limb.osim");
    tlbf_model_desc d;
    tlbf_notes n;
    double t0 = now();
    read_ok(path, NULL, &d, &n);
    double t1 = now();
    print_message("upper_limb.osim read in %.1f ms (reported, not asserted)\n", 1e3 * (t1 - t0));
    assert_int_equal(d.n_bodies, 61);    /* grep -c '<Body name' (ground included) */
    assert_int_equal(d.n_joints, 60);    /* 40 CustomJoint + 20 WeldJoint */
    assert_int_equal(d.n_coords, 94);    /* grep -c '<Coordinate name' */
    assert_int_equal(d.n_couplings, 79); /* grep -c '<CoordinateCouplerConstraint' */
    assert_int_equal(d.n_muscles, 50);   /* 51 <Schutte1993Muscle, one in <defaults> */
    assert_int_equal(d.n_wrap_objects, 52);
    assert_int_equal(d.n_meshes, 33); /* NOTES section 6: 33 .vtp names */
    int nweld = 0, ncustom = 0;
    for (int i = 0; i < d.n_joints; ++i) {
        nweld += d.joints[i].type == TLBF_JOINT_WELD;
        ncustom += d.joints[i].type == TLBF_JOINT_CUSTOM;
    }
    assert_int_equal(nweld, 20);
    assert_int_equal(ncustom, 40);
    /* NOTES section 5: 21 ellipsoids, 16 cylinders, 12 tori, 3 spheres; 3 inactive */
    int nt[4] = {0}, inactive = 0;
    for (int i = 0; i < d.n_wrap_objects; ++i) {
        nt[d.wrap_objects[i].type]++;
        inactive += !d.wrap_objects[i].active;
    }
    assert_int_equal(nt[TLBF_WRAP_ELLIPSOID], 21);
    assert_int_equal(nt[TLBF_WRAP_CYLINDER], 16);
    assert_int_equal(nt[TLBF_WRAP_TORUS], 12);
    assert_int_equal(nt[TLBF_WRAP_SPHERE], 3);
    assert_int_equal(inactive, 3);
    /* NOTES section 4: 91 PathWraps, 39 hybrid; 5 ConditionalPathPoints */
    int nwraps = 0, nhybrid = 0, ncond = 0;
    for (int i = 0; i < d.n_muscles; ++i) {
        assert_string_equal(d.muscles[i].class_name, "Schutte1993Muscle");
        nwraps += d.muscles[i].n_wraps;
        for (int w = 0; w < d.muscles[i].n_wraps; ++w)
            nhybrid += !strcmp(d.muscles[i].wraps[w].method, "hybrid");
        for (int p = 0; p < d.muscles[i].n_points; ++p)
            ncond += d.muscles[i].points[p].type == TLBF_POINT_CONDITIONAL;
    }
    assert_int_equal(nwraps, 91);
    assert_int_equal(nhybrid, 39);
    assert_int_equal(ncond, 5);
    /* all massless (NOTES section 1): kept; validate() refuses, the kinematic check accepts */
    for (int b = 0; b < d.n_bodies; ++b)
        assert_near(d.bodies[b].mass, 0.0, 0.0);
    tlbf_error err;
    assert_int_not_equal(tlbf_model_desc_validate(&d, &err), 0);
    assert_non_null(strstr(err.message, "mass"));
    assert_int_equal(tlbf_model_desc_validate_ex(&d, TLBF_VALIDATE_KINEMATIC, &err), 0);

    /* joints (NOTES section 2), 10902 style: location_in_parent */
    const tlbf_joint_desc *e = joint(&d, "elbow");
    assert_int_equal(e->parent, tlbf_model_find_body(&d, "humerus"));
    assert_int_equal(e->child, tlbf_model_find_body(&d, "ulna"));
    assert_vec(e->in_parent.translation, (double[]){0.0061, -0.2904, -0.0123}, 3, 1e-15);
    assert_vec(e->axes[2].axis, (double[]){0.0494, 0.0366, 0.99811}, 3, 1e-5);
    assert_int_equal(e->axes[2].coords[0], tlbf_model_find_coordinate(&d, "elbow_flexion"));
    /* sternoclavicular: no <function> with one coordinate = identity */
    const tlbf_joint_desc *sc = joint(&d, "sternoclavicular");
    assert_vec(sc->in_parent.translation, (double[]){0.006325, 0.00693, 0.025465}, 3, 1e-15);
    assert_vec(sc->axes[0].axis, (double[]){0.0153, 0.98930, -0.14510}, 3, 1e-5);
    assert_near(fval(&sc->axes[0].function, 0.37), 0.37, 0);
    assert_int_equal(d.coords[sc->coords[0]].motion, TLBF_MOTION_ROTATIONAL);
    /* acromioclavicular coordinate order r2, r3, r1 (its CoordinateSet) */
    const tlbf_joint_desc *ac = joint(&d, "acromioclavicular");
    assert_int_equal(ac->n_coords, 3);
    assert_string_equal(d.coords[ac->coords[0]].name, "acromioclavicular_r2");
    assert_string_equal(d.coords[ac->coords[2]].name, "acromioclavicular_r1");
    /* radiocarpal flexion through the spline (-pi/2, pi/2) -> (-pi/4, pi/4): 0.5 flexion */
    const tlbf_joint_desc *rc = joint(&d, "radiocarpal");
    const int flex = tlbf_model_find_coordinate(&d, "flexion");
    int found = 0;
    for (int k = 0; k < 3; ++k) {
        if (rc->axes[k].n_coords == 1 && rc->axes[k].coords[0] == flex) {
            assert_near(fval(&rc->axes[k].function, 0.8), 0.4, 1e-12);
            found = 1;
        }
    }
    assert_true(found);
    assert_int_equal(d.coords[flex].motion, TLBF_MOTION_COUPLED);
    /* elv_angle: range -1.5708..2.2689, clamped */
    const tlbf_coordinate_desc *q = &d.coords[tlbf_model_find_coordinate(&d, "elv_angle")];
    assert_vec(q->range, (double[]){-1.570796326795, 2.268928027593}, 2, 1e-12);
    assert_true(q->clamped);
    assert_false(q->locked);

    /* couplings: NOTES section 3 (NaturalCubicSplines through (0,0) and one point) */
    static const struct {
        const char *dep;
        double slope;
    } cpl[] = {{"sternoclavicular_r2", -0.2420}, {"sternoclavicular_r3", 0.1025},
               {"acromioclavicular_r1", 0.1780}, {"acromioclavicular_r2", -0.0490},
               {"acromioclavicular_r3", 0.3960}, {"unrotscap_r2", 0.2420},
               {"unrotscap_r3", -0.1025},        {"unrothum_r1", -0.1780},
               {"unrothum_r2", 0.0490},          {"unrothum_r3", -0.3960},
               {"shoulder1_r2", -1.0},           {"proximal_distal_r3", 0.5}};
    for (size_t i = 0; i < sizeof cpl / sizeof cpl[0]; ++i) {
        const tlbf_coupling_desc *k = coupling(&d, cpl[i].dep);
        assert_true(k->active);
        for (double x = 0.3; x < 1.3; x += 0.45)
            assert_near(fval(&k->function, x), cpl[i].slope * x, 5e-4 * x);
    }
    /* sternoclavicular_r2 exactly: the file's end point (2.617993877991, -0.633554518474) */
    assert_near(fval(&coupling(&d, "sternoclavicular_r2")->function, 1.0),
                -0.633554518474 / 2.617993877991, 1e-14);
    /* proximal_distal_r1 = spline of deviation through (-0.174533, -0.261799), (0,0), ... */
    const tlbf_coupling_desc *pd = coupling(&d, "proximal_distal_r1");
    assert_near(fval(&pd->function, -0.174533), -0.261799, 1e-6);
    assert_near(fval(&pd->function, 0.436332), 0.436332, 1e-6);

    /* deltoids (NOTES section 4) with max_contraction_velocity from <defaults> */
    const tlbf_muscle_desc *m = muscle(&d, "DELT1");
    assert_near(m->max_isometric_force, 1142.6, 1e-12);
    assert_near(m->optimal_fiber_length, 0.0976, 1e-15);
    assert_near(m->tendon_slack_length, 0.093, 1e-15);
    assert_near(m->pennation_angle, 0.383972435439, 1e-15);
    assert_near(m->max_contraction_velocity, 0.0, 0.0);
    assert_int_equal(m->n_points, 4);
    assert_string_equal(d.wrap_objects[m->wraps[1].wrap_object].name, "DELT1hh");
    assert_int_equal(m->wraps[1].range[0], 2);
    assert_int_equal(m->wraps[1].range[1], 3);
    assert_string_equal(m->wraps[0].method, ""); /* not given: OpenSim's default (hybrid) */
    assert_int_equal(m->wraps[0].range[0], -1);
    const tlbf_muscle_desc *d2 = muscle(&d, "DELT2");
    assert_int_equal(d2->points[1].body, tlbf_model_find_body(&d, "DELT2pt2"));
    const tlbf_wrap_object_desc *w = &d.wrap_objects[tlbf_model_find_wrap_object(&d, "Deltoid2")];
    assert_int_equal(w->type, TLBF_WRAP_ELLIPSOID);
    assert_false(w->active);
    assert_string_equal(w->quadrant, "-y");
    assert_vec(w->radii, (double[]){0.03, 0.04, 0.035}, 3, 1e-15);
    assert_vec(w->frame.rotation_xyz, (double[]){3.13042255, -1.54880518, -1.31423293}, 3, 1e-15);
    const tlbf_wrap_object_desc *t = &d.wrap_objects[tlbf_model_find_wrap_object(&d, "Delt3")];
    assert_int_equal(t->type, TLBF_WRAP_TORUS);
    assert_near(t->inner_radius, 0.04, 1e-15);
    assert_near(t->outer_radius, 0.06, 1e-15);
    assert_string_equal(t->quadrant, "all");
    /* DELT2pt2a moves by splines of shoulder_elv: ty (0,0) -> (pi, -0.0781) */
    const tlbf_joint_desc *pt = joint(&d, "DELT2pt2a");
    assert_int_equal(pt->axes[4].n_coords, 1);
    const tlbf_coupling_desc *ty = coupling(&d, "DELT2pt2a_ty");
    assert_near(fval(&ty->function, 3.14159265358979323846 / 2), -0.0781 / 2, 1e-6);
    assert_int_equal(d.coords[pt->coords[1]].motion, TLBF_MOTION_TRANSLATIONAL);
    /* the three default curves are read into every muscle (no notes): the
     * active curve's knot at x = 1.045 holds 0.993333 (upper_limb.osim:18) */
    assert_int_equal(n.count, 0);
    for (int i = 0; i < d.n_muscles; ++i) {
        assert_true(d.muscles[i].has_active_force_length);
        assert_true(d.muscles[i].has_passive_force_length);
        assert_true(d.muscles[i].has_tendon_force_length);
        assert_false(d.muscles[i].has_force_velocity);
    }
    assert_near(fval(&d.muscles[0].active_force_length, 1.045), 0.993333, 1e-15);
    /* meshes: bare names with scale 1 */
    assert_string_equal(d.meshes[0].file, "thorax.vtp");
    assert_int_equal(d.meshes[0].frame_body, tlbf_model_find_body(&d, "thorax"));
    tlbf_notes_free(&n);
    tlbf_model_desc_free(&d);
}

/* ------------------------------------------------ small edge-case files */

static void rot(const double a[3], double R[9])
{
    tlbf_rotation_from_xyz(a, R);
}

static void test_v4_edge(void **state)
{
    (void)state;
    tlbf_model_desc d;
    tlbf_notes n;
    read_ok(tlbf_test_source("tests/data/osim/v4_edge.osim"), NULL, &d, &n);
    assert_int_equal(d.n_bodies, 3);
    assert_vec(d.gravity, (double[]){0, 0, -9.81}, 3, 0);
    /* hinge: parent frame = ground_offset2, itself offset from ground_offset */
    const tlbf_joint_desc *h = joint(&d, "hinge");
    assert_int_equal(h->type, TLBF_JOINT_PIN);
    assert_int_equal(h->parent, 0);
    double a1[3] = {0.3, -0.2, 0.5}, t1[3] = {0.1, 0.2, 0.3};
    double a2[3] = {-0.1, 0.4, 0.2}, t2[3] = {0.05, -0.04, 0.02};
    double R1[9], R2[9], R[9], Rg[9], tref[3];
    rot(a1, R1);
    rot(a2, R2);
    for (int i = 0; i < 3; ++i) {
        tref[i] = t1[i];
        for (int j = 0; j < 3; ++j) {
            tref[i] += R1[i + 3 * j] * t2[j];
            R[i + 3 * j] = 0;
            for (int k = 0; k < 3; ++k)
                R[i + 3 * j] += R1[i + 3 * k] * R2[k + 3 * j];
        }
    }
    rot(h->in_parent.rotation_xyz, Rg);
    assert_vec(Rg, R, 9, 1e-14);
    assert_vec(h->in_parent.translation, tref, 3, 1e-15);
    assert_vec(h->in_child.translation, (double[]){0, 0, 0}, 3, 0);
    const tlbf_coordinate_desc *q1 = &d.coords[h->coords[0]];
    assert_string_equal(q1->name, "q1");
    assert_true(q1->clamped);
    assert_near(q1->default_value, 0.25, 0);
    assert_vec(q1->range, (double[]){-1, 2}, 2, 0);
    assert_int_equal(q1->motion, TLBF_MOTION_ROTATIONAL);
    /* slide: parent frame by a relative path up to the model */
    const tlbf_joint_desc *s = joint(&d, "slide");
    assert_int_equal(s->parent, tlbf_model_find_body(&d, "link1"));
    assert_vec(s->in_parent.translation, (double[]){0, -0.3, 0}, 3, 0);
    /* rotation1 = 0.5 * (1 + 2 q + 3 q^2) (PolynomialFunction lists the highest power first) */
    assert_near(fval(&s->axes[0].function, 2.0), 0.5 * (1 + 4 + 12), 1e-14);
    assert_near(s->axes[0].function.scale, 0.5, 0);
    /* omitted axes: OpenSim's default axis directions, constant 0 */
    assert_vec(s->axes[2].axis, (double[]){0, 0, 1}, 3, 0);
    assert_int_equal(s->axes[2].n_coords, 0);
    assert_vec(s->axes[5].axis, (double[]){0, 0, 1}, 3, 0);
    const tlbf_coordinate_desc *q2 = &d.coords[s->coords[0]];
    assert_true(q2->locked);
    assert_near(q2->default_value, 0.5, 0);
    assert_int_equal(q2->motion, TLBF_MOTION_COUPLED); /* drives two axes */
    /* link1: inertia with a product; link2: 3 principal moments */
    assert_vec(d.bodies[1].inertia, (double[]){0.02, 0.01, 0.02, 0.001, 0, 0}, 6, 0);
    assert_vec(d.bodies[2].inertia, (double[]){0.01, 0.005, 0.01, 0, 0, 0}, 6, 0);
    assert_int_equal(d.n_meshes, 1);
    assert_string_equal(d.meshes[0].file, "link1.stl");
    assert_vec(d.meshes[0].scale, (double[]){1, 2, 3}, 3, 0);
    /* wraps */
    const tlbf_wrap_object_desc *ring = &d.wrap_objects[tlbf_model_find_wrap_object(&d, "ring")];
    assert_false(ring->active);
    assert_int_equal(ring->type, TLBF_WRAP_TORUS);
    assert_string_equal(ring->quadrant, "all");
    assert_vec(ring->frame.rotation_xyz, (double[]){0.1, 0.2, 0.3}, 3, 0);
    const tlbf_wrap_object_desc *ball = &d.wrap_objects[tlbf_model_find_wrap_object(&d, "ball")];
    assert_string_equal(ball->quadrant, "y");
    assert_true(ball->active);
    /* muscle points in an offset frame are moved into the body frame */
    const tlbf_muscle_desc *m = muscle(&d, "m1");
    assert_string_equal(m->class_name, "Millard2012EquilibriumMuscle");
    assert_int_equal(m->n_points, 4);
    assert_int_equal(m->points[1].type, TLBF_POINT_CONDITIONAL);
    assert_int_equal(m->points[1].body, 1);
    assert_vec(m->points[1].location, (double[]){0.01, -0.3, 0}, 3, 1e-17);
    assert_int_equal(m->points[1].coordinate, h->coords[0]);
    assert_vec(m->points[1].range, (double[]){-0.5, 0.5}, 2, 0);
    const tlbf_path_point_desc *mp = &m->points[2];
    assert_int_equal(mp->type, TLBF_POINT_MOVING);
    assert_int_equal(mp->moving_coordinate[0], h->coords[0]);
    assert_int_equal(mp->moving_coordinate[2], -1);
    assert_near(fval(&mp->moving_function[0], 1.0), 0.02, 1e-15);  /* a knot */
    assert_near(fval(&mp->moving_function[1], 0.3), -0.35, 1e-15); /* -0.05 - 0.3 */
    assert_near(fval(&mp->moving_function[2], 0.3), 0.0, 0);
    assert_near(param(m, "activation_time_constant"), 0.015, 0);
    assert_string_equal(d.wrap_objects[m->wraps[0].wrap_object].name, "ball");
    assert_string_equal(m->wraps[0].method, "midpoint");
    assert_int_equal(m->wraps[0].range[0], 1);
    assert_int_equal(m->wraps[0].range[1], 3);
    const tlbf_muscle_desc *pa = muscle(&d, "pa");
    assert_near(pa->max_isometric_force, 42, 0);
    /* the Millard curve object's parameter, by object and property name */
    assert_near(param(m, "ActiveForceLengthCurve.min_norm_active_fiber_length"), 0.47, 0);
    assert_false(m->has_active_force_length);
    /* notes with lines: the spring, the markers */
    assert_int_equal(n.count, 2);
    assert_true(has_note(&n, "v4_edge.osim:183: <SpringGeneralizedForce> ignored", NULL));
    assert_true(has_note(&n, "v4_edge.osim:189: <MarkerSet> ignored", "markers"));
    tlbf_notes_free(&n);
    tlbf_model_desc_free(&d);
}

/* PlanarJoint and SliderJoint become the custom joints they are */
static void test_planar_slider(void **state)
{
    (void)state;
    tlbf_model_desc d;
    tlbf_notes n;
    read_ok(tlbf_test_source("tests/data/osim/v4_planar.osim"), NULL, &d, &n);
    assert_int_equal(n.count, 0);
    const tlbf_joint_desc *p = joint(&d, "ground_pelvis");
    assert_int_equal(p->type, TLBF_JOINT_CUSTOM);
    assert_int_equal(p->n_coords, 3);
    const int tilt = tlbf_model_find_coordinate(&d, "pelvis_tilt");
    const int tx = tlbf_model_find_coordinate(&d, "pelvis_tx");
    const int ty = tlbf_model_find_coordinate(&d, "pelvis_ty");
    assert_vec(p->axes[0].axis, (double[]){0, 0, 1}, 3, 0);
    assert_int_equal(p->axes[0].coords[0], tilt);
    assert_vec(p->axes[3].axis, (double[]){1, 0, 0}, 3, 0);
    assert_int_equal(p->axes[3].coords[0], tx);
    assert_vec(p->axes[4].axis, (double[]){0, 1, 0}, 3, 0);
    assert_int_equal(p->axes[4].coords[0], ty);
    assert_near(fval(&p->axes[4].function, 0.9), 0.9, 0);
    for (int k = 0; k < 6; ++k)
        assert_int_equal(p->axes[k].n_coords, (k == 0 || k == 3 || k == 4) ? 1 : 0);
    assert_int_equal(d.coords[tilt].motion, TLBF_MOTION_ROTATIONAL);
    assert_int_equal(d.coords[tx].motion, TLBF_MOTION_TRANSLATIONAL);
    assert_int_equal(d.coords[ty].motion, TLBF_MOTION_TRANSLATIONAL);
    assert_near(d.coords[ty].default_value, 0.9, 0);
    const tlbf_joint_desc *r = joint(&d, "rail");
    assert_int_equal(r->type, TLBF_JOINT_CUSTOM);
    assert_int_equal(r->axes[3].coords[0], tlbf_model_find_coordinate(&d, "rail_x"));
    assert_int_equal(r->axes[0].n_coords + r->axes[1].n_coords + r->axes[2].n_coords +
                         r->axes[4].n_coords + r->axes[5].n_coords,
                     0);
    tlbf_error err;
    assert_int_equal(tlbf_model_desc_validate(&d, &err), 0);

    /* compiled, the poses are Simbody's Planar and Slider by definition:
     * pelvis at (x, y, 0) rotated by Rz(tilt); the sled at
     * p_pelvis + Rz(tilt) (s, 0, 0) */
    tlbf_system *sys = NULL;
    tlbf_state *st = NULL;
    int rc = tlbf_system_build(&d, &sys, &err);
    if (rc) print_message("build: %s\n", err.message);
    assert_int_equal(rc, 0);
    assert_int_equal(tlbf_state_create(sys, &st, &err), 0);
    assert_int_equal(tlbf_system_n(sys), 4);
    double q[4] = {0};
    const double th = 0.7, x = 0.3, y = -0.2, sl = 0.25;
    q[tlbf_system_find_coordinate(sys, "pelvis_tilt")] = th;
    q[tlbf_system_find_coordinate(sys, "pelvis_tx")] = x;
    q[tlbf_system_find_coordinate(sys, "pelvis_ty")] = y;
    q[tlbf_system_find_coordinate(sys, "rail_x")] = sl;
    assert_int_equal(tlbf_state_set_q(sys, st, q, &err), 0);
    tlbf_sb_transform X;
    assert_int_equal(tlbf_body_pose(sys, st, tlbf_model_find_body(&d, "pelvis"), &X, &err), 0);
    assert_vec(X.p, (double[]){x, y, 0}, 3, 1e-14);
    const double Rz[9] = {cos(th), sin(th), 0, -sin(th), cos(th), 0, 0, 0, 1};
    assert_vec(X.R, Rz, 9, 1e-14);
    double ps[3];
    assert_int_equal(tlbf_station_position(sys, st, tlbf_model_find_body(&d, "sled"),
                                           (double[]){0, 0, 0}, ps, &err),
                     0);
    assert_vec(ps, (double[]){x + cos(th) * sl, y + sin(th) * sl, 0}, 3, 1e-14);
    tlbf_state_free(st);
    tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
}

static void test_v3_defaults_and_memory(void **state)
{
    (void)state;
    const char *path = tlbf_test_source("tests/data/osim/v3_defaults.osim");
    tlbf_model_desc d, dm;
    tlbf_notes n, nm;
    read_ok(path, NULL, &d, &n);
    assert_int_equal(n.count, 0); /* the empty MarkerSet is not worth a note */
    const tlbf_muscle_desc *m = muscle(&d, "mus");
    assert_near(m->max_isometric_force, 546.0, 0);  /* from <defaults> */
    assert_near(m->optimal_fiber_length, 0.1, 0);   /* its own */
    assert_near(m->pennation_angle, 0.1396, 0);     /* from <defaults> */
    assert_near(m->max_contraction_velocity, 0, 0); /* from <defaults> */
    assert_near(param(m, "damping"), 0.1, 0);       /* from <defaults> */
    assert_string_equal(m->points[0].name, "mus-P1");
    assert_int_equal(m->points[0].body, 0);
    const tlbf_joint_desc *j = joint(&d, "shoulder");
    assert_vec(j->in_parent.translation, (double[]){0.1, 0.2, 0.3}, 3, 0);
    assert_vec(j->in_parent.rotation_xyz, (double[]){0, 0.5, 0}, 3, 0);
    assert_vec(j->in_child.translation, (double[]){0, 0.01, 0}, 3, 0);
    assert_int_equal(d.coords[j->coords[0]].motion, TLBF_MOTION_ROTATIONAL);
    assert_int_equal(d.coords[j->coords[1]].motion, TLBF_MOTION_COUPLED);
    assert_near(fval(&j->axes[0].function, 0.7), 0.7, 0); /* no function: identity */
    assert_near(fval(&j->axes[1].function, 0.5), 0.25, 1e-15);
    assert_vec(d.coords[j->coords[1]].range, (double[]){-9, 9}, 2, 0);
    assert_false(d.coords[j->coords[1]].clamped);
    /* coupler: scale_factor 2 times the spline (0,0)-(2,-0.5) */
    assert_int_equal(d.n_couplings, 1);
    assert_near(fval(&d.couplings[0].function, 1.0), -0.5, 1e-15);
    assert_int_equal(d.n_meshes, 2);
    assert_string_equal(d.meshes[1].file, "hand.vtp");
    assert_vec(d.meshes[1].scale, (double[]){2, 2, 2}, 3, 0);

    /* the same text from memory gives the same description */
    size_t len;
    char *buf = tlbf_test_read_file(path, &len);
    assert_non_null(buf);
    tlbf_error err;
    assert_int_equal(tlbf_model_read_osim_memory(buf, len, "mem.osim", NULL, &dm, &nm, &err), 0);
    assert_true(tlbf_model_desc_equal(&d, &dm));
    free(buf);
    tlbf_notes_free(&nm);
    tlbf_model_desc_free(&dm);
    tlbf_notes_free(&n);
    tlbf_model_desc_free(&d);
}

/* ----------------------------------------------------------- bad input */

static void test_bad_inputs(void **state)
{
    (void)state;
    static const struct {
        const char *file;
        int code;
        const char *m1, *m2;
    } cases[] = {
        {"bad_truncated.osim", TLBF_EPARSE, "bad_truncated.osim:69: malformed XML",
         "Premature end"},
        {"bad_parent_body.osim", TLBF_EINVAL,
         "bad_parent_body.osim:49:", "parent body 'nosuchbody' not found"},
        {"bad_path_body.osim", TLBF_EINVAL, "bad_path_body.osim:27:", "body 'forearm' not found"},
        {"bad_coupler_coordinate.osim", TLBF_EINVAL,
         "bad_coupler_coordinate.osim:98:", "'nosuchcoord' not found"},
        {"bad_function.osim", TLBF_EUNSUPPORTED,
         "bad_function.osim:100:", "<GCVSpline> is not supported"},
        {"bad_knots.osim", TLBF_EINVAL, "bad_knots.osim:76:", "strictly increasing"},
        {"bad_joint_type.osim", TLBF_EUNSUPPORTED,
         "bad_joint_type.osim:48:", "<EllipsoidJoint> is not supported"},
        {"bad_constraint.osim", TLBF_EUNSUPPORTED,
         "bad_constraint.osim:95:", "<WeldConstraint> is not supported"},
        {"bad_units.osim", TLBF_EUNSUPPORTED, "bad_units.osim:37:", "millimeters"},
        {"bad_number.osim", TLBF_EPARSE, "bad_number.osim:50:", "'0.1 zero 0.3'"},
        {"bad_cycle.osim", TLBF_EINVAL, "bad_cycle.osim:18:", "cycle"},
        {"bad_frame_path.osim", TLBF_EINVAL,
         "bad_frame_path.osim:19:", "'/bodyset/nosuchframe' not found"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        char rel[256];
        snprintf(rel, sizeof rel, "tests/data/osim/%s", cases[i].file);
        tlbf_model_desc d;
        tlbf_notes n;
        tlbf_error err;
        tlbf_error_clear(&err);
        int rc = tlbf_model_read_osim(tlbf_test_source(rel), NULL, &d, &n, &err);
        print_message("%-28s -> %s\n", cases[i].file, err.message);
        assert_int_equal(rc, cases[i].code);
        assert_int_equal(err.code, cases[i].code);
        assert_non_null(strstr(err.message, cases[i].m1));
        assert_non_null(strstr(err.message, cases[i].m2));
        assert_int_equal(d.n_bodies, 0); /* nothing left behind */
        assert_null(d.bodies);
        assert_int_equal(n.count, 0);
    }
    /* memory: garbage, empty, wrong root, missing file */
    static const struct {
        const char *text;
        int code;
        const char *m;
    } mem[] = {
        {"", TLBF_EPARSE, "mem.osim"},
        {"not xml at all", TLBF_EPARSE, "malformed XML"},
        {"<?xml version=\"1.0\"?>\n<foo/>", TLBF_EINVAL, "not an OpenSim model"},
        {"<OpenSimDocument Version=\"30000\"><Model name=\"x\"/></OpenSimDocument>", TLBF_EINVAL,
         "no body named 'ground'"},
        {"<OpenSimDocument><Model><BodySet><objects><Body name=\"ground\"/>"
         "<Body name=\"b\"><mass>1</mass></Body></objects></BodySet></Model></OpenSimDocument>",
         TLBF_EINVAL, "body 'b' has no joint"},
        {"<!DOCTYPE m [<!ENTITY e SYSTEM \"http://example.invalid/x\">]><Model>&e;</Model>",
         TLBF_EINVAL, "no body named 'ground'"},
    };
    for (size_t i = 0; i < sizeof mem / sizeof mem[0]; ++i) {
        tlbf_model_desc d;
        tlbf_error err;
        tlbf_error_clear(&err);
        int rc = tlbf_model_read_osim_memory(mem[i].text, strlen(mem[i].text), "mem.osim", NULL, &d,
                                             NULL, &err);
        print_message("memory case %zu -> %s\n", i, err.message);
        assert_int_equal(rc, mem[i].code);
        assert_non_null(strstr(err.message, mem[i].m));
    }
    tlbf_model_desc d;
    tlbf_error err;
    assert_int_equal(tlbf_model_read_osim("/nonexistent/x.osim", NULL, &d, NULL, &err), TLBF_EIO);
    assert_non_null(strstr(err.message, "/nonexistent/x.osim"));
}

static void test_strict(void **state)
{
    (void)state;
    tlbf_osim_options strict = {1};
    tlbf_model_desc d;
    tlbf_notes n;
    tlbf_error err;
    /* v4_edge has two notes: strict turns them into an error that names the first */
    int rc = tlbf_model_read_osim(tlbf_test_source("tests/data/osim/v4_edge.osim"), &strict, &d, &n,
                                  &err);
    assert_int_equal(rc, TLBF_EUNSUPPORTED);
    assert_non_null(strstr(err.message, "v4_edge.osim:183: <SpringGeneralizedForce>"));
    assert_non_null(strstr(err.message, "--strict: 2 kinds"));
    assert_int_equal(n.count, 2); /* the notes are still there, for the report */
    assert_null(d.bodies);
    tlbf_notes_free(&n);
    /* a file without notes reads the same under strict */
    rc = tlbf_model_read_osim(tlbf_test_source("tests/data/osim/v3_defaults.osim"), &strict, &d, &n,
                              &err);
    assert_int_equal(rc, 0);
    assert_int_equal(n.count, 0);
    tlbf_model_desc_free(&d);
}

/* --------------------------------------------- convert and read back */

/* Convert, write JSON, read back: the same description. MoBL's two
 * sign-flipped inertias (see test_mobl) are physical as converted, so the
 * file round-trips like the others. With --strict the flip is refused. */
static void roundtrip(const char *rel)
{
    const char *path = tlbf_test_data(rel);
    tlbf_model_desc a, b;
    tlbf_notes n;
    read_ok(path, NULL, &a, &n);
    tlbf_notes_free(&n);
    char *text = NULL;
    tlbf_error err;
    assert_int_equal(tlbf_model_write_json_string(&a, &text, &err), 0);
    int rc;
    rc = tlbf_model_read_json_string(text, "roundtrip.json", NULL, &b, &err);
    if (rc) print_message("%s: read back: %s\n", rel, err.message);
    assert_int_equal(rc, 0);
    assert_true(tlbf_model_desc_equal(&a, &b));
    print_message("%s: %zu bytes of JSON, read back equal\n", rel, strlen(text));
    free(text);
    tlbf_model_desc_free(&a);
    tlbf_model_desc_free(&b);
}

static void test_json_roundtrip(void **state)
{
    (void)state;
    roundtrip("arm26/arm26.osim");
    roundtrip("mobl2016_ideal_muscles/mobl_2016_ideal_muscles.osim");
    roundtrip("holzbaur2005_upper_limb/upper_limb.osim");
}

static void test_cli_convert(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(path, "arm26/arm26.osim");
    char cmd[4096], out[2048];
    char *text = NULL;
    snprintf(out, sizeof out, "%s/arm26.json", tlbf_test_tmpdir());
    snprintf(cmd, sizeof cmd, "'%s' convert '%s' '%s'", tlbf_test_exe(), path, out);
    int rc = tlbf_test_run(cmd, &text);
    print_message("%s", text ? text : "");
    assert_int_equal(rc, 0);
    char expect[4200];
    snprintf(expect, sizeof expect, "tlbf: note: %s:1555: <MarkerSet> ignored", path);
    assert_non_null(strstr(text, expect));
    assert_non_null(strstr(text, "wrote"));
    free(text);
    /* what was written reads back as the same description */
    tlbf_model_desc a, b;
    tlbf_notes n;
    tlbf_error err;
    read_ok(path, NULL, &a, &n);
    tlbf_notes_free(&n);
    assert_int_equal(tlbf_model_read_json(out, NULL, &b, &err), 0);
    assert_true(tlbf_model_desc_equal(&a, &b));
    tlbf_model_desc_free(&a);
    tlbf_model_desc_free(&b);
    /* --strict: the markers are an error, nothing is written */
    snprintf(out, sizeof out, "%s/arm26-strict.json", tlbf_test_tmpdir());
    snprintf(cmd, sizeof cmd, "'%s' convert --strict '%s' '%s'", tlbf_test_exe(), path, out);
    rc = tlbf_test_run(cmd, &text);
    assert_int_equal(rc, 1);
    snprintf(expect, sizeof expect, "tlbf: error: %s:1555: <MarkerSet> ignored", path);
    assert_non_null(strstr(text, expect));
    free(text);
    FILE *f = fopen(out, "r");
    assert_null(f);
    /* usage */
    snprintf(cmd, sizeof cmd, "'%s' convert --help", tlbf_test_exe());
    rc = tlbf_test_run(cmd, &text);
    assert_int_equal(rc, 0);
    assert_non_null(strstr(text, "usage: tlbf convert IN.osim OUT.json"));
    free(text);
    snprintf(cmd, sizeof cmd, "'%s' convert '%s'", tlbf_test_exe(), path);
    rc = tlbf_test_run(cmd, &text);
    assert_int_equal(rc, 2);
    free(text);
}

/* A bad file: exit 1 and the reader's message (no reference data needed). */
static void test_cli_convert_bad_file(void **state)
{
    (void)state;
    char cmd[4096], expect[4096];
    char *text = NULL;
    snprintf(cmd, sizeof cmd, "'%s' convert '%s' '%s/x.json'", tlbf_test_exe(),
             tlbf_test_source("tests/data/osim/bad_parent_body.osim"), tlbf_test_tmpdir());
    int rc = tlbf_test_run(cmd, &text);
    assert_int_equal(rc, 1);
    snprintf(expect, sizeof expect,
             "tlbf: error: %s:49:", tlbf_test_source("tests/data/osim/bad_parent_body.osim"));
    assert_non_null(strstr(text, expect));
    free(text);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_v4_edge),
        cmocka_unit_test(test_planar_slider),
        cmocka_unit_test(test_v3_defaults_and_memory),
        cmocka_unit_test(test_bad_inputs),
        cmocka_unit_test(test_strict),
        cmocka_unit_test(test_cli_convert_bad_file),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_arm26),       cmocka_unit_test(test_mobl),
        cmocka_unit_test(test_upper_limb),  cmocka_unit_test(test_json_roundtrip),
        cmocka_unit_test(test_cli_convert),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, NULL, NULL);
}
