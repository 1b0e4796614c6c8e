/* test_shoulder_muscles_reference.c - the muscles of the shipped shoulder
 * (models/shoulder_desapio13.json, docs/models.md "Muscles"):
 * - data-free: the three variants carry the same muscles and wrap objects;
 *   the ground positions of every path point (and the via-point polylines)
 *   of constrained and simple differ from holzbaur's by the figures
 *   docs/models.md gives (computed there by scripts/make_shoulder_model.py
 *   --measure, an independent forward-kinematics evaluator);
 * - reference: every muscle's parameters, path points, path wraps and wrap
 *   objects equal those of Holzbaur's upper_limb.osim read by tlbf's OpenSim
 *   reader, and in the holzbaur variant every path point lies where the
 *   import puts it, to 1e-12 m at random poses. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"
#include "tlbf_model.h"
#include "tlbf_dynamics.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const double PI = 3.14159265358979323846;
#define MODEL "models/shoulder_desapio13.json"
#define N_MUSCLES 20

/* docs/models.md, in the model's order */
static const char *const MUSCLES[N_MUSCLES] = {
    "DELT1", "DELT2",   "DELT3",  "SUPSP",  "INFSP",   "SUBSC",   "TMIN",
    "TMAJ",  "PECM1",   "PECM2",  "PECM3",  "LAT1",    "LAT2",    "LAT3",
    "CORB",  "TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort"};

typedef struct posed {
    tlbf_model_desc d;
    tlbf_system *sys;
    tlbf_state *st;
    double *q;      /* system coordinates */
    double *q_desc; /* every description coordinate */
} posed;

static void posed_from_desc(posed *p)
{
    tlbf_error err;
    int rc = tlbf_system_build(&p->d, &p->sys, &err);
    if (rc) print_error("%s\n", err.message);
    assert_int_equal(rc, 0);
    assert_int_equal(tlbf_state_create(p->sys, &p->st, &err), 0);
    p->q = calloc((size_t)tlbf_system_n(p->sys), sizeof *p->q);
    p->q_desc = calloc((size_t)p->d.n_coords, sizeof *p->q_desc);
    assert_non_null(p->q);
    assert_non_null(p->q_desc);
}

static void posed_open(posed *p, const char *variant)
{
    tlbf_error err;
    int rc = tlbf_model_read_json(tlbf_test_source(MODEL), variant, &p->d, &err);
    if (rc) print_error("%s\n", err.message);
    assert_int_equal(rc, 0);
    posed_from_desc(p);
}

static void posed_close(posed *p)
{
    free(p->q);
    free(p->q_desc);
    tlbf_state_free(p->st);
    tlbf_system_free(p->sys);
    tlbf_model_desc_free(&p->d);
}

/* Independent coordinates by name (others 0), dependents assembled. */
static void posed_set(posed *p, int n, const char *const *names, const double *values)
{
    tlbf_error err;
    memset(p->q, 0, (size_t)tlbf_system_n(p->sys) * sizeof *p->q);
    for (int k = 0; k < n; ++k) {
        const int i = tlbf_system_find_coordinate(p->sys, names[k]);
        assert_true(i >= 0);
        p->q[i] = values[k];
    }
    assert_int_equal(tlbf_state_set_q(p->sys, p->st, p->q, &err), 0);
    assert_int_equal(tlbf_state_assemble(p->sys, p->st, &err), 0);
    assert_int_equal(tlbf_state_desc_q(p->sys, p->st, p->q_desc, NULL), 0);
}

/* Ground position of a path point at the current pose; *active says whether
 * a conditional point is in the path. */
static void point_ground(posed *p, const tlbf_path_point_desc *pt, double x[3], int *active)
{
    tlbf_error err;
    double loc[3];
    for (int a = 0; a < 3; ++a) {
        const int c = pt->moving_coordinate[a];
        loc[a] = pt->type != TLBF_POINT_MOVING ? pt->location[a]
            : c >= 0 ? tlbf_function_value(&pt->moving_function[a], &p->q_desc[c])
                     : tlbf_function_value(&pt->moving_function[a], loc);
    }
    assert_int_equal(tlbf_station_position(p->sys, p->st, pt->body, loc, x, &err), 0);
    *active = 1;
    if (pt->type == TLBF_POINT_CONDITIONAL) {
        const double v = p->q_desc[pt->coordinate];
        *active = v >= pt->range[0] && v <= pt->range[1];
    }
}

static double dist3(const double *a, const double *b)
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                (a[2] - b[2]) * (a[2] - b[2]));
}

static const char *body_name(const tlbf_model_desc *d, int b)
{
    return d->bodies[b].name;
}

/* ------------------------------------------- the variants agree */

/* The same Hill curves, knot for knot (a curve the file leaves out is the
 * model's own in both). */
static void assert_same_curves(const tlbf_muscle_desc *a, const tlbf_muscle_desc *b)
{
    for (int k = 0; k < TLBF_MUSCLE_CURVE_COUNT; ++k) {
        int ha, hb;
        const tlbf_function *fa = tlbf_muscle_curve_const(a, k, &ha);
        const tlbf_function *fb = tlbf_muscle_curve_const(b, k, &hb);
        assert_int_equal(ha, hb);
        if (!ha) continue;
        assert_int_equal(fa->type, fb->type);
        assert_int_equal(fa->n, fb->n);
        assert_near(fa->scale, fb->scale, 0.0);
        for (int i = 0; i < fa->n; ++i) {
            if (fa->x) assert_near(fa->x[i], fb->x[i], 0.0);
            if (fa->y) assert_near(fa->y[i], fb->y[i], 0.0);
            if (fa->c) assert_near(fa->c[i], fb->c[i], 0.0);
        }
    }
}

static void assert_same_function_values(const tlbf_function *a, const tlbf_function *b, double lo,
                                        double hi)
{
    for (int s = 0; s <= 20; ++s) {
        double x = lo + (hi - lo) * s / 20.0;
        assert_near(tlbf_function_value(a, &x), tlbf_function_value(b, &x), 0.0);
    }
}

static void assert_same_muscle(const tlbf_model_desc *da, const tlbf_muscle_desc *a,
                               const tlbf_model_desc *db, const tlbf_muscle_desc *b)
{
    assert_string_equal(a->name, b->name);
    assert_string_equal(a->class_name, b->class_name);
    assert_near(a->max_isometric_force, b->max_isometric_force, 0.0);
    assert_near(a->optimal_fiber_length, b->optimal_fiber_length, 0.0);
    assert_near(a->tendon_slack_length, b->tendon_slack_length, 0.0);
    assert_near(a->pennation_angle, b->pennation_angle, 0.0);
    assert_near(a->max_contraction_velocity, b->max_contraction_velocity, 0.0);
    assert_int_equal(a->n_params, b->n_params);
    assert_same_curves(a, b);
    assert_int_equal(a->n_points, b->n_points);
    for (int k = 0; k < a->n_points; ++k) {
        const tlbf_path_point_desc *p = &a->points[k], *q = &b->points[k];
        assert_string_equal(p->name, q->name);
        assert_int_equal(p->type, q->type);
        assert_string_equal(body_name(da, p->body), body_name(db, q->body));
        for (int i = 0; i < 3; ++i)
            assert_near(p->location[i], q->location[i], 0.0);
        if (p->type == TLBF_POINT_CONDITIONAL) {
            assert_string_equal(da->coords[p->coordinate].name, db->coords[q->coordinate].name);
            assert_near(p->range[0], q->range[0], 0.0);
            assert_near(p->range[1], q->range[1], 0.0);
        }
        if (p->type == TLBF_POINT_MOVING)
            for (int i = 0; i < 3; ++i) {
                assert_string_equal(da->coords[p->moving_coordinate[i]].name,
                                    db->coords[q->moving_coordinate[i]].name);
                assert_same_function_values(&p->moving_function[i], &q->moving_function[i], -PI,
                                            PI);
            }
    }
    assert_int_equal(a->n_wraps, b->n_wraps);
    for (int k = 0; k < a->n_wraps; ++k) {
        const tlbf_wrap_object_desc *wa = &da->wrap_objects[a->wraps[k].wrap_object];
        const tlbf_wrap_object_desc *wb = &db->wrap_objects[b->wraps[k].wrap_object];
        assert_string_equal(wa->name, wb->name);
        assert_string_equal(a->wraps[k].method, b->wraps[k].method);
        assert_int_equal(a->wraps[k].range[0], b->wraps[k].range[0]);
        assert_int_equal(a->wraps[k].range[1], b->wraps[k].range[1]);
    }
}

static void assert_same_wrap_object(const tlbf_model_desc *da, const tlbf_wrap_object_desc *a,
                                    const tlbf_model_desc *db, const tlbf_wrap_object_desc *b)
{
    assert_string_equal(a->name, b->name);
    assert_int_equal(a->type, b->type);
    assert_string_equal(body_name(da, a->body), body_name(db, b->body));
    for (int i = 0; i < 3; ++i) {
        assert_near(a->frame.translation[i], b->frame.translation[i], 0.0);
        assert_near(a->frame.rotation_xyz[i], b->frame.rotation_xyz[i], 0.0);
    }
    switch (a->type) {
    case TLBF_WRAP_CYLINDER: assert_near(a->length, b->length, 0.0); /* fall through */
    case TLBF_WRAP_SPHERE: assert_near(a->radius, b->radius, 0.0); break;
    case TLBF_WRAP_ELLIPSOID:
        for (int i = 0; i < 3; ++i)
            assert_near(a->radii[i], b->radii[i], 0.0);
        break;
    case TLBF_WRAP_TORUS:
        assert_near(a->inner_radius, b->inner_radius, 0.0);
        assert_near(a->outer_radius, b->outer_radius, 0.0);
        break;
    }
    assert_string_equal(a->quadrant, b->quadrant);
    assert_int_equal(a->active, b->active);
}

static void test_variants_carry_the_same_muscles(void **state)
{
    (void)state;
    const char *variants[3] = {"constrained", "simple", "holzbaur"};
    tlbf_model_desc d[3];
    tlbf_error err;
    for (int v = 0; v < 3; ++v) {
        int rc = tlbf_model_read_json(tlbf_test_source(MODEL), variants[v], &d[v], &err);
        if (rc) print_error("%s\n", err.message);
        assert_int_equal(rc, 0);
        assert_int_equal(d[v].n_muscles, N_MUSCLES);
        for (int m = 0; m < N_MUSCLES; ++m)
            assert_string_equal(d[v].muscles[m].name, MUSCLES[m]);
    }
    for (int v = 1; v < 3; ++v) {
        for (int m = 0; m < N_MUSCLES; ++m)
            assert_same_muscle(&d[0], &d[0].muscles[m], &d[v], &d[v].muscles[m]);
        assert_int_equal(d[v].n_wrap_objects, d[0].n_wrap_objects);
        for (int w = 0; w < d[0].n_wrap_objects; ++w)
            assert_same_wrap_object(&d[0], &d[0].wrap_objects[w], &d[v], &d[v].wrap_objects[w]);
    }
    for (int v = 0; v < 3; ++v)
        tlbf_model_desc_free(&d[v]);
}

/* ----------------------- how far constrained/simple put the points */

/* scripts/make_shoulder_model.py POINT_GRID (degrees): the body grid of
 * test_shoulder_model.c without the wrist, which no point depends on */
#define N_GRID 5
static const char *const GRID_NAMES[N_GRID] = {"elv_angle", "shoulder_elv", "shoulder_rot",
                                               "elbow_flexion", "pro_sup"};
static const double GRID_VALUES[N_GRID][7] = {{-90, -45, 0, 45, 90, 130},
                                              {0, 30, 60, 90, 120, 150, 180},
                                              {-90, -35, 20},
                                              {0, 65, 130},
                                              {-90, 0, 90}};
static const int GRID_COUNT[N_GRID] = {6, 7, 3, 3, 3};

/* per muscle (and all points, last row): max and sum of squares of the
 * point distance and of the polyline length difference */
typedef struct point_stats {
    double max_dp[N_MUSCLES + 1], ss_dp[N_MUSCLES + 1], max_dl[N_MUSCLES + 1], ss_dl[N_MUSCLES + 1];
    long n_dp[N_MUSCLES + 1], n_dl[N_MUSCLES + 1];
} point_stats;

static void add_sample(double v, double *max, double *ss, long *n)
{
    *max = fmax(*max, v);
    *ss += v * v;
    ++*n;
}

/* Compare muscle m's points in a and h at the current poses. */
static void compare_muscle(posed *a, posed *h, int m, point_stats *ps)
{
    const tlbf_muscle_desc *ma = &a->d.muscles[m], *mh = &h->d.muscles[m];
    double la = 0, lh = 0, pa[3], ph[3], prev_a[3], prev_h[3];
    int have_prev = 0;
    for (int k = 0; k < ma->n_points; ++k) {
        int act_a, act_h;
        point_ground(a, &ma->points[k], pa, &act_a);
        point_ground(h, &mh->points[k], ph, &act_h);
        assert_int_equal(act_a, act_h); /* pro_sup is the same in both */
        const double d = dist3(pa, ph);
        add_sample(d, &ps->max_dp[m], &ps->ss_dp[m], &ps->n_dp[m]);
        add_sample(d, &ps->max_dp[N_MUSCLES], &ps->ss_dp[N_MUSCLES], &ps->n_dp[N_MUSCLES]);
        if (!act_a) continue;
        if (have_prev) {
            la += dist3(pa, prev_a);
            lh += dist3(ph, prev_h);
        }
        memcpy(prev_a, pa, sizeof pa);
        memcpy(prev_h, ph, sizeof ph);
        have_prev = 1;
    }
    const double dl = fabs(la - lh);
    add_sample(dl, &ps->max_dl[m], &ps->ss_dl[m], &ps->n_dl[m]);
    add_sample(dl, &ps->max_dl[N_MUSCLES], &ps->ss_dl[N_MUSCLES], &ps->n_dl[N_MUSCLES]);
}

static void measure_points(const char *variant, point_stats *ps)
{
    posed a, h;
    posed_open(&a, variant);
    posed_open(&h, "holzbaur");
    assert_int_equal(a.d.n_muscles, N_MUSCLES);
    memset(ps, 0, sizeof *ps);
    int idx[N_GRID] = {0};
    long poses = 0;
    for (;;) {
        double qind[N_GRID];
        for (int k = 0; k < N_GRID; ++k)
            qind[k] = GRID_VALUES[k][idx[k]] * PI / 180.0;
        posed_set(&a, N_GRID, GRID_NAMES, qind);
        posed_set(&h, N_GRID, GRID_NAMES, qind);
        for (int m = 0; m < N_MUSCLES; ++m)
            compare_muscle(&a, &h, m, ps);
        ++poses;
        int k = 0;
        while (k < N_GRID && ++idx[k] == GRID_COUNT[k])
            idx[k++] = 0;
        if (k == N_GRID) break;
    }
    print_message("%s vs holzbaur over %ld poses: path points' ground positions, via-point "
                  "polyline lengths (mm):\n",
                  variant, poses);
    for (int m = 0; m <= N_MUSCLES; ++m)
        print_message("  %-11s points: max %7.2f  RMS %7.2f   polyline: max %7.2f  RMS %7.2f\n",
                      m < N_MUSCLES ? MUSCLES[m] : "all points", 1000 * ps->max_dp[m],
                      1000 * sqrt(ps->ss_dp[m] / ps->n_dp[m]), 1000 * ps->max_dl[m],
                      1000 * sqrt(ps->ss_dl[m] / ps->n_dl[m]));
    posed_close(&a);
    posed_close(&h);
}

/* docs/models.md, "What the 13-coordinate chain does to the paths": per
 * muscle, then all points: {points max, points RMS, polyline max, polyline
 * RMS} in mm. */
static const double DOC_POINTS_CONSTRAINED[N_MUSCLES + 1][4] = {
    {139.47, 56.92, 49.45, 23.41},  {159.53, 53.01, 35.20, 15.33}, {89.86, 35.92, 37.09, 14.36},
    {47.87, 16.32, 33.49, 10.61},   {46.38, 22.46, 26.33, 11.86},  {41.58, 19.96, 14.48, 6.45},
    {70.03, 29.31, 29.30, 9.89},    {87.72, 40.48, 36.14, 13.21},  {54.66, 20.91, 24.55, 13.38},
    {55.95, 19.38, 31.99, 17.40},   {56.66, 21.32, 35.28, 17.69},  {50.02, 18.13, 19.78, 7.03},
    {68.20, 23.80, 36.10, 17.92},   {90.90, 29.78, 51.01, 27.74},  {176.70, 63.43, 17.56, 8.31},
    {373.02, 145.05, 36.64, 15.49}, {373.02, 152.23, 0.00, 0.00},  {373.02, 153.62, 0.00, 0.00},
    {403.44, 117.53, 29.99, 9.71},  {403.44, 137.50, 13.90, 6.71}, {403.44, 88.19, 51.01, 14.04},
};
static const double DOC_POINTS_SIMPLE[N_MUSCLES + 1][4] = {
    {140.07, 58.13, 63.98, 29.56}, {118.24, 58.88, 35.20, 15.33}, {88.46, 40.19, 37.09, 14.36},
    {88.46, 50.25, 33.49, 10.61},  {88.46, 39.81, 26.33, 11.86},  {88.46, 40.22, 14.48, 6.45},
    {88.46, 43.82, 29.30, 9.89},   {88.83, 54.42, 36.14, 13.21},  {88.46, 37.87, 33.37, 10.27},
    {88.46, 32.00, 53.09, 20.40},  {88.46, 32.00, 66.47, 30.60},  {88.61, 36.06, 41.73, 16.07},
    {129.61, 43.80, 25.12, 9.09},  {140.92, 49.83, 34.00, 15.17}, {91.01, 50.39, 17.56, 8.31},
    {88.46, 46.42, 36.64, 15.49},  {88.46, 50.60, 0.00, 0.00},    {88.46, 50.60, 0.00, 0.00},
    {88.46, 49.31, 29.99, 9.71},   {92.11, 50.35, 13.90, 6.71},   {140.92, 46.64, 66.47, 14.76},
};

static void check_points_against_doc(const point_stats *ps, const double doc[N_MUSCLES + 1][4])
{
    for (int m = 0; m <= N_MUSCLES; ++m) {
        const double got[4] = {1000 * ps->max_dp[m], 1000 * sqrt(ps->ss_dp[m] / ps->n_dp[m]),
                               1000 * ps->max_dl[m], 1000 * sqrt(ps->ss_dl[m] / ps->n_dl[m])};
        for (int k = 0; k < 4; ++k)
            assert_near(got[k], doc[m][k], 0.006); /* the doc's 2 decimals */
    }
}

static void test_point_difference_constrained(void **state)
{
    (void)state;
    point_stats ps;
    measure_points("constrained", &ps);
    check_points_against_doc(&ps, DOC_POINTS_CONSTRAINED);
}

static void test_point_difference_simple(void **state)
{
    (void)state;
    point_stats ps;
    measure_points("simple", &ps);
    check_points_against_doc(&ps, DOC_POINTS_SIMPLE);
}

/* ------------------------------------------- against upper_limb.osim */

/* Holzbaur's file read by tlbf's OpenSim reader, with masses on the bones so
 * that it compiles (as test_shoulder_model does; the massless point bodies
 * stay kinematic-only). */
static void open_import(posed *p, const char *path)
{
    tlbf_notes notes = {0, NULL};
    tlbf_osim_options oo = {0};
    tlbf_error err;
    int rc = tlbf_model_read_osim(path, &oo, &p->d, &notes, &err);
    if (rc) print_error("%s\n", err.message);
    assert_int_equal(rc, 0);
    tlbf_notes_free(&notes);
    for (int b = 1; b < p->d.n_bodies; ++b) {
        if (strstr(p->d.bodies[b].name, "pt")) continue;
        p->d.bodies[b].mass = 0.5;
        p->d.bodies[b].inertia[0] = p->d.bodies[b].inertia[1] = p->d.bodies[b].inertia[2] = 1e-3;
    }
    posed_from_desc(p);
}

/* The model's name of an import body: the thorax is the model's ground. */
static const char *model_body_name(const tlbf_model_desc *od, int b)
{
    return strcmp(od->bodies[b].name, "thorax") ? od->bodies[b].name : "ground";
}

static int joint_of_child(const tlbf_model_desc *d, int body)
{
    for (int j = 0; j < d->n_joints; ++j)
        if (d->joints[j].child == body) return j;
    return -1;
}

static int coupling_of(const tlbf_model_desc *d, int dependent)
{
    for (int c = 0; c < d->n_couplings; ++c)
        if (d->couplings[c].dependent == dependent) return c;
    return -1;
}

/* A moving point of the model against the import's fixed point on a
 * moving-point body (its joint's translations coupled to joint angles):
 * same parent bone, same independent coordinates, and component a of the
 * location = the coupler of translation a + the point's location there. */
static void assert_moving_point_is_import(const tlbf_model_desc *d, const tlbf_path_point_desc *p,
                                          const tlbf_model_desc *od, const tlbf_path_point_desc *op)
{
    assert_int_equal(op->type, TLBF_POINT_FIXED);
    const int j = joint_of_child(od, op->body);
    assert_true(j >= 0);
    const tlbf_joint_desc *oj = &od->joints[j];
    assert_string_equal(body_name(d, p->body), model_body_name(od, oj->parent));
    for (int a = 0; a < 3; ++a) {
        const tlbf_axis_desc *ax = &oj->axes[3 + a];
        assert_int_equal(ax->n_coords, 1);
        assert_near(ax->axis[a], 1.0, 0.0);
        const int c = coupling_of(od, ax->coords[0]);
        assert_true(c >= 0);
        const tlbf_coupling_desc *cp = &od->couplings[c];
        assert_string_equal(d->coords[p->moving_coordinate[a]].name,
                            od->coords[cp->independent[0]].name);
        for (int s = 0; s <= 20; ++s) {
            double x = -PI + 2 * PI * s / 20.0;
            double t = tlbf_function_value(&cp->function, &x);
            double want = tlbf_function_value(&ax->function, &t) + op->location[a];
            assert_near(tlbf_function_value(&p->moving_function[a], &x), want, 1e-15);
        }
    }
}

static void assert_points_are_import(const tlbf_model_desc *d, const tlbf_muscle_desc *m,
                                     const tlbf_model_desc *od, const tlbf_muscle_desc *om)
{
    assert_int_equal(m->n_points, om->n_points);
    for (int k = 0; k < m->n_points; ++k) {
        const tlbf_path_point_desc *p = &m->points[k], *op = &om->points[k];
        assert_string_equal(p->name, op->name);
        if (p->type == TLBF_POINT_MOVING) {
            assert_moving_point_is_import(d, p, od, op);
            continue;
        }
        assert_int_equal(p->type, op->type);
        assert_string_equal(body_name(d, p->body), model_body_name(od, op->body));
        for (int i = 0; i < 3; ++i)
            assert_near(p->location[i], op->location[i], 0.0);
        if (p->type == TLBF_POINT_CONDITIONAL) {
            assert_string_equal(d->coords[p->coordinate].name, od->coords[op->coordinate].name);
            assert_near(p->range[0], op->range[0], 0.0);
            assert_near(p->range[1], op->range[1], 0.0);
        }
    }
}

static void assert_wraps_are_import(const tlbf_model_desc *d, const tlbf_muscle_desc *m,
                                    const tlbf_model_desc *od, const tlbf_muscle_desc *om)
{
    assert_int_equal(m->n_wraps, om->n_wraps);
    for (int k = 0; k < m->n_wraps; ++k) {
        const tlbf_wrap_object_desc *w = &d->wrap_objects[m->wraps[k].wrap_object];
        const tlbf_wrap_object_desc *ow = &od->wrap_objects[om->wraps[k].wrap_object];
        assert_string_equal(w->name, ow->name);
        assert_string_equal(m->wraps[k].method, om->wraps[k].method);
        assert_int_equal(m->wraps[k].range[0], om->wraps[k].range[0]);
        assert_int_equal(m->wraps[k].range[1], om->wraps[k].range[1]);
        assert_int_equal(w->type, ow->type);
        assert_string_equal(body_name(d, w->body), model_body_name(od, ow->body));
        for (int i = 0; i < 3; ++i) {
            assert_near(w->frame.translation[i], ow->frame.translation[i], 0.0);
            assert_near(w->frame.rotation_xyz[i], ow->frame.rotation_xyz[i], 0.0);
            assert_near(w->radii[i], ow->radii[i], 0.0);
        }
        assert_near(w->radius, ow->radius, 0.0);
        assert_near(w->length, ow->length, 0.0);
        assert_near(w->inner_radius, ow->inner_radius, 0.0);
        assert_near(w->outer_radius, ow->outer_radius, 0.0);
        assert_string_equal(w->quadrant, ow->quadrant);
        assert_int_equal(w->active, ow->active);
    }
}

static void assert_parameters_are_import(const tlbf_muscle_desc *m, const tlbf_muscle_desc *om)
{
    assert_string_equal(m->class_name, om->class_name);
    assert_near(m->max_isometric_force, om->max_isometric_force, 0.0);
    assert_near(m->optimal_fiber_length, om->optimal_fiber_length, 0.0);
    assert_near(m->tendon_slack_length, om->tendon_slack_length, 0.0);
    assert_near(m->pennation_angle, om->pennation_angle, 0.0);
    assert_near(m->max_contraction_velocity, om->max_contraction_velocity, 0.0);
    assert_int_equal(m->n_params, om->n_params);
    for (int i = 0; i < m->n_params; ++i) {
        assert_string_equal(m->params[i].name, om->params[i].name);
        assert_near(m->params[i].value, om->params[i].value, 0.0);
    }
    assert_same_curves(m, om);
}

static void test_muscles_equal_upper_limb_osim(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(path, "holzbaur2005_upper_limb/upper_limb.osim");
    tlbf_notes notes = {0, NULL};
    tlbf_osim_options oo = {0};
    tlbf_error err;
    tlbf_model_desc od;
    assert_int_equal(tlbf_model_read_osim(path, &oo, &od, &notes, &err), 0);
    tlbf_notes_free(&notes);
    const char *variants[3] = {"constrained", "simple", "holzbaur"};
    for (int v = 0; v < 3; ++v) {
        tlbf_model_desc d;
        int rc = tlbf_model_read_json(tlbf_test_source(MODEL), variants[v], &d, &err);
        if (rc) print_error("%s\n", err.message);
        assert_int_equal(rc, 0);
        assert_int_equal(d.n_muscles, N_MUSCLES);
        for (int m = 0; m < N_MUSCLES; ++m) {
            const int om = tlbf_model_find_muscle(&od, d.muscles[m].name);
            assert_true(om >= 0);
            assert_parameters_are_import(&d.muscles[m], &od.muscles[om]);
            /* frames carry over unchanged: body-fixed data is the file's in
             * every variant (docs/models.md) */
            assert_points_are_import(&d, &d.muscles[m], &od, &od.muscles[om]);
            assert_wraps_are_import(&d, &d.muscles[m], &od, &od.muscles[om]);
        }
        tlbf_model_desc_free(&d);
    }
    tlbf_model_desc_free(&od);
}

/* In the holzbaur variant every path point (conditional ones whether active
 * or not) is where the import puts it, at random poses of the 7 independent
 * coordinates inside their ranges. */
static void test_points_at_upper_limb_osim_positions(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(path, "holzbaur2005_upper_limb/upper_limb.osim");
    posed o, h;
    open_import(&o, path);
    posed_open(&h, "holzbaur");
    static const char *const names[7] = {"elv_angle",     "shoulder_elv", "shoulder_rot",
                                         "elbow_flexion", "pro_sup",      "deviation",
                                         "flexion"};
    double lo[7], hi[7];
    for (int k = 0; k < 7; ++k) {
        const int c = tlbf_model_find_coordinate(&h.d, names[k]);
        assert_true(c >= 0);
        lo[k] = h.d.coords[c].range[0];
        hi[k] = h.d.coords[c].range[1];
    }
    srand(20051);
    double worst = 0;
    long compared = 0;
    for (int pose = 0; pose < 200; ++pose) {
        double qind[7];
        for (int k = 0; k < 7; ++k)
            qind[k] = lo[k] + (hi[k] - lo[k]) * rand() / (double)RAND_MAX;
        posed_set(&o, 7, names, qind);
        posed_set(&h, 7, names, qind);
        for (int m = 0; m < h.d.n_muscles; ++m) {
            const tlbf_muscle_desc *hm = &h.d.muscles[m];
            const tlbf_muscle_desc *om = &o.d.muscles[tlbf_model_find_muscle(&o.d, hm->name)];
            assert_int_equal(hm->n_points, om->n_points);
            for (int k = 0; k < hm->n_points; ++k) {
                double xh[3], xo[3];
                int ah, ao;
                point_ground(&h, &hm->points[k], xh, &ah);
                point_ground(&o, &om->points[k], xo, &ao);
                assert_int_equal(ah, ao);
                worst = fmax(worst, dist3(xh, xo));
                ++compared;
            }
        }
    }
    print_message("holzbaur variant vs upper_limb.osim: %ld path points at 200 random poses, "
                  "largest distance %.2e m\n",
                  compared, worst);
    assert_below(worst, 1e-12);
    posed_close(&o);
    posed_close(&h);
}

/* ------------------------------- the analytic engine on the shoulder */

/* A muscle set on the constrained variant, analytic engine. */
typedef struct shoulder_set {
    posed p;
    tlbf_muscle_set *set;
    int n, r, n_ind;
} shoulder_set;

static void shoulder_set_open(shoulder_set *s)
{
    tlbf_error err;
    posed_open(&s->p, "constrained");
    int rc = tlbf_muscle_set_create(s->p.sys, TLBF_PATHS_ANALYTIC, &s->set, &err);
    if (rc) print_error("%s\n", err.message);
    assert_int_equal(rc, 0);
    s->n = tlbf_system_n(s->p.sys);
    s->r = tlbf_muscle_set_count(s->set);
    s->n_ind = tlbf_muscle_set_n_independent(s->set);
    assert_int_equal(s->r, N_MUSCLES);
}

static void shoulder_set_close(shoulder_set *s)
{
    tlbf_muscle_set_free(s->set);
    posed_close(&s->p);
}

/* Random independent coordinates within their ranges, dependents
 * assembled; q gets the system coordinates. */
static void random_shoulder_pose(shoulder_set *s, double *q)
{
    tlbf_error err;
    memset(q, 0, (size_t)s->n * sizeof *q);
    for (int c = 0; c < s->n_ind; ++c) {
        const int i = tlbf_muscle_set_independent(s->set, c);
        const tlbf_coordinate_desc *cd = &s->p.d.coords[tlbf_system_coordinate_desc(s->p.sys, i)];
        q[i] = cd->range[0] + (cd->range[1] - cd->range[0]) * rand() / (double)RAND_MAX;
    }
    assert_int_equal(tlbf_state_set_q(s->p.sys, s->p.st, q, &err), 0);
    assert_int_equal(tlbf_state_assemble(s->p.sys, s->p.st, &err), 0);
    tlbf_state_get_q(s->p.sys, s->p.st, q);
}

/* L against central differences (h = 1e-6) of the lengths, per muscle,
 * over random poses; a difference across a contact change is not used.
 * Over ellipsoids and tori too: the engine's forces carry the wrap
 * plane's tilt and the tangent points' sensitivities (docs/paths.md). */
static void test_shoulder_fd_per_muscle(void **state)
{
    (void)state;
    shoulder_set s;
    shoulder_set_open(&s);
    tlbf_error err;
    const int n = s.n, r = s.r;
    double *q0 = calloc((size_t)n, sizeof *q0), *q = calloc((size_t)n, sizeof *q);
    double *L = calloc((size_t)r * n, sizeof *L), *lp = calloc((size_t)r, sizeof *lp),
           *lm = calloc((size_t)r, sizeof *lm), worst[N_MUSCLES] = {0};
    unsigned long long m0[N_MUSCLES];
    int poses = 0, differences = 0, refused = 0;
    srand(9101);
    for (int t = 0; t < 40; ++t) {
        random_shoulder_pose(&s, q0);
        /* at about 2% of random poses TMAJ and LAT1-3 do not settle
         * (docs/paths.md): TLBF_ENUMERIC with a message, skipped here */
        int rc = tlbf_muscle_paths(s.set, s.p.st, NULL, L, NULL, &err);
        if (rc == TLBF_ENUMERIC && strstr(err.message, "did not settle")) {
            ++refused;
            continue;
        }
        assert_int_equal(rc, 0);
        for (int i = 0; i < r; ++i)
            m0[i] = tlbf_muscle_path_contact_mask(s.set, i);
        ++poses;
        for (int j = 0; j < n; ++j)
            for (int side = 0; side < 2; ++side) {
                memcpy(q, q0, (size_t)n * sizeof *q);
                q[j] += side ? -1e-6 : 1e-6;
                assert_int_equal(tlbf_state_set_q(s.p.sys, s.p.st, q, &err), 0);
                rc = tlbf_muscle_paths(s.set, s.p.st, side ? lm : lp, NULL, NULL, &err);
                for (int i = 0; rc && i < r; ++i)
                    if (!tlbf_muscle_path_solved(s.set, i)) (side ? lm : lp)[i] = NAN;
                assert_true(rc == 0 || rc == TLBF_ENUMERIC);
                for (int i = 0; i < r; ++i)
                    if (tlbf_muscle_path_contact_mask(s.set, i) != m0[i]) (side ? lm : lp)[i] = NAN;
                if (!side) continue;
                for (int i = 0; i < r; ++i) {
                    const double e = fabs(L[i + (size_t)r * j] - (lp[i] - lm[i]) / 2e-6);
                    if (isnan(e)) continue;
                    worst[i] = fmax(worst[i], e);
                    ++differences;
                }
            }
    }
    print_message("shoulder, constrained, analytic engine: max |L - dl/dq (central, h = 1e-6)| "
                  "over %d random poses (%d differences; %d poses refused):\n",
                  poses, differences, refused);
    double all_worst = 0;
    for (int i = 0; i < r; ++i) {
        print_message("  %-9s %.2e m\n", tlbf_muscle_set_desc(s.set, i)->name, worst[i]);
        all_worst = fmax(all_worst, worst[i]);
    }
    /* every muscle, ellipsoids and tori included (the 1e-6 m) */
    assert_below(all_worst, 1e-6);
    assert_true(refused <= 4);
    free(q0);
    free(q);
    free(L);
    free(lp);
    free(lm);
    shoulder_set_close(&s);
}

#ifdef TLBF_SANITIZED
#define SWEEP_STEPS 200
#else
#define SWEEP_STEPS 1000
#endif

/* The moment-arm jumps without a contact change that OpenSim's hybrid
 * ellipsoid method makes itself (docs/paths.md, "Where OpenSim's length
 * jumps or kinks"): SUBSC over SUBSCAP in the shoulder_rot sweep, where
 * Frans' c1 crosses the medial axis of its cross-section (near -1.486 rad,
 * the wrap flips side) and where the fan-Frans blend weight hits its floor
 * (near -0.758 rad, a kink in the length). */
static int opensim_jump(const char *coord, const char *muscle, double at)
{
    if (strcmp(coord, "shoulder_rot") || strcmp(muscle, "SUBSC")) return 0;
    return fabs(at + 1.486) < 0.01 || fabs(at + 0.758) < 0.01;
}

/* SWEEP_STEPS-step sweeps of each of the 7 independent coordinates over
 * its range, the others at their defaults: every muscle solves at every
 * step, and every moment-arm jump is a contact change or one of the
 * listed places. */
static void test_shoulder_sweeps(void **state)
{
    (void)state;
    shoulder_set s;
    shoulder_set_open(&s);
    tlbf_error err;
    const int r = s.r, p = s.n_ind;
    double *q = calloc((size_t)s.n, sizeof *q), *at = calloc(SWEEP_STEPS, sizeof *at);
    double *arms = calloc((size_t)SWEEP_STEPS * r * p, sizeof *arms);
    unsigned long long *masks = calloc((size_t)SWEEP_STEPS * r, sizeof *masks);
    int defects = 0, listed = 0, contacts = 0;
    double *q_default = calloc((size_t)s.n, sizeof *q_default);
    tlbf_state *defaults;
    assert_int_equal(tlbf_state_create(s.p.sys, &defaults, &err), 0);
    tlbf_state_get_q(s.p.sys, defaults, q_default);
    tlbf_state_free(defaults);
    for (int c = 0; c < p; ++c) {
        const int coord = tlbf_muscle_set_independent(s.set, c);
        const char *cname = tlbf_system_coordinate_name(s.p.sys, coord);
        const tlbf_coordinate_desc *cd =
            &s.p.d.coords[tlbf_system_coordinate_desc(s.p.sys, coord)];
        for (int k = 0; k < SWEEP_STEPS; ++k) {
            memcpy(q, q_default, (size_t)s.n * sizeof *q);
            q[coord] = cd->range[0] + (cd->range[1] - cd->range[0]) * k / (SWEEP_STEPS - 1);
            at[k] = q[coord];
            assert_int_equal(tlbf_state_set_q(s.p.sys, s.p.st, q, &err), 0);
            assert_int_equal(tlbf_state_assemble(s.p.sys, s.p.st, &err), 0);
            int rc = tlbf_muscle_moment_arms(s.set, s.p.st, NULL, arms + (size_t)k * r * p, &err);
            if (rc) print_error("%s = %.4f: %s\n", cname, q[coord], err.message);
            assert_int_equal(rc, 0);
            for (int i = 0; i < r; ++i)
                masks[(size_t)k * r + i] = tlbf_muscle_path_contact_mask(s.set, i);
        }
        tlbf_moment_arm_jump jumps[256];
        const int nj = tlbf_moment_arm_jumps(SWEEP_STEPS, r, p, arms, masks, NULL, jumps, 256, &err);
        assert_true(nj >= 0 && nj <= 256);
        for (int k = 0; k < nj; ++k) {
            const tlbf_moment_arm_jump *j = &jumps[k];
            const char *muscle = tlbf_muscle_set_desc(s.set, j->muscle)->name;
            const int known = !j->contact_changed && opensim_jump(cname, muscle, at[j->step]);
            print_message("  %s sweep: %s about %s %.5f -> %.5f m at %.4f (%s)\n", cname, muscle,
                          tlbf_system_coordinate_name(s.p.sys,
                                                      tlbf_muscle_set_independent(s.set, j->column)),
                          j->before, j->after, at[j->step],
                          j->contact_changed ? "a wrap touches or leaves"
                          : known            ? "OpenSim's hybrid ellipsoid, listed"
                                             : "NO CONTACT CHANGE");
            contacts += j->contact_changed;
            listed += known;
            defects += !j->contact_changed && !known;
        }
    }
    print_message("shoulder sweeps (%d steps x %d coordinates, 20 muscles): every sample solved; "
                  "%d jumps at contact changes, %d at the listed places, %d elsewhere\n",
                  SWEEP_STEPS, p, contacts, listed, defects);
    assert_int_equal(defects, 0);
    free(q_default);
    free(q);
    free(at);
    free(arms);
    free(masks);
    shoulder_set_close(&s);
}

/* arm26 (Thelen muscles over ellipsoids and cylinders) swept over the
 * shoulder's elevation range in 1000 steps, the elbow at its default:
 * every path solves, every moment-arm jump is a contact change (BIClong
 * and TRIlong used to flip side near -78 and 109 degrees, where Frans'
 * closest point left its symmetry plane on a side chosen by round-off). */
static void test_arm26_shoulder_sweep(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(path, "arm26/arm26.osim");
    tlbf_notes notes = {0, NULL};
    tlbf_osim_options oo = {0};
    tlbf_error err;
    posed a;
    int rc = tlbf_model_read_osim(path, &oo, &a.d, &notes, &err);
    if (rc) print_error("%s\n", err.message);
    assert_int_equal(rc, 0);
    tlbf_notes_free(&notes);
    posed_from_desc(&a);
    tlbf_muscle_set *set;
    assert_int_equal(tlbf_muscle_set_create(a.sys, TLBF_PATHS_ANALYTIC, &set, &err), 0);
    const int r = tlbf_muscle_set_count(set), p = tlbf_muscle_set_n_independent(set);
    const int coord = tlbf_system_find_coordinate(a.sys, "r_shoulder_elev");
    assert_true(coord >= 0);
    const tlbf_coordinate_desc *cd = &a.d.coords[tlbf_system_coordinate_desc(a.sys, coord)];
    enum { steps = 1000 };
    double *arms = calloc((size_t)steps * r * p, sizeof *arms), *at = calloc(steps, sizeof *at);
    unsigned long long *masks = calloc((size_t)steps * r, sizeof *masks);
    tlbf_state_get_q(a.sys, a.st, a.q);
    for (int k = 0; k < steps; ++k) {
        at[k] = a.q[coord] = cd->range[0] + (cd->range[1] - cd->range[0]) * k / (steps - 1);
        assert_int_equal(tlbf_state_set_q(a.sys, a.st, a.q, &err), 0);
        rc = tlbf_muscle_moment_arms(set, a.st, NULL, arms + (size_t)k * r * p, &err);
        if (rc) print_error("r_shoulder_elev = %.4f: %s\n", at[k], err.message);
        assert_int_equal(rc, 0);
        for (int i = 0; i < r; ++i)
            masks[(size_t)k * r + i] = tlbf_muscle_path_contact_mask(set, i);
    }
    tlbf_moment_arm_jump jumps[64];
    const int nj = tlbf_moment_arm_jumps(steps, r, p, arms, masks, NULL, jumps, 64, &err);
    assert_true(nj >= 0 && nj <= 64);
    int defects = 0;
    for (int k = 0; k < nj; ++k) {
        print_message("  arm26 shoulder sweep: %s jumps %.5f -> %.5f m at %.4f (%s)\n",
                      tlbf_muscle_set_desc(set, jumps[k].muscle)->name, jumps[k].before,
                      jumps[k].after, at[jumps[k].step],
                      jumps[k].contact_changed ? "a wrap touches or leaves" : "NO CONTACT CHANGE");
        defects += !jumps[k].contact_changed;
    }
    assert_int_equal(defects, 0);
    free(arms);
    free(at);
    free(masks);
    tlbf_muscle_set_free(set);
    posed_close(&a);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_variants_carry_the_same_muscles),
        cmocka_unit_test(test_point_difference_constrained),
        cmocka_unit_test(test_point_difference_simple),
        cmocka_unit_test(test_shoulder_fd_per_muscle),
        cmocka_unit_test(test_shoulder_sweeps),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_muscles_equal_upper_limb_osim),
        cmocka_unit_test(test_points_at_upper_limb_osim_positions),
        cmocka_unit_test(test_arm26_shoulder_sweep),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, NULL, NULL);
}
