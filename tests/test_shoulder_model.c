/* test_shoulder_model.c - the shipped shoulder (models/shoulder_desapio13.json):
 * the three variants load and compile with the sizes of docs/math.md sec. 5; the
 * constrained variant's Phi is eq. (37) with Holzbaur's slopes and satisfies
 * S_p Phi^T = I_6; `tlbf info --json` and `tlbf check` agree; the pose
 * differences to the holzbaur variant are the figures docs/models.md gives
 * (computed there by scripts/make_shoulder_model.py --measure, an
 * independent forward-kinematics evaluator). */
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

static tlbf_system *load(const char *variant, tlbf_model_desc *d)
{
    tlbf_error err;
    tlbf_system *sys = NULL;
    int rc = tlbf_model_read_json(tlbf_test_source(MODEL), variant, d, &err);
    if (rc) print_error("%s\n", err.message);
    assert_int_equal(rc, 0);
    rc = tlbf_system_build(d, &sys, &err);
    if (rc) print_error("%s\n", err.message);
    assert_int_equal(rc, 0);
    return sys;
}

/* The chapter's q1..q13 (docs/math.md 5.1, NOTES "Mapping to the chapter's 13 q's"). */
static const char *const CHAPTER_Q[13] = {"sternoclavicular_r2",
                                          "sternoclavicular_r3",
                                          "acromioclavicular_r1",
                                          "acromioclavicular_r2",
                                          "acromioclavicular_r3",
                                          "elv_angle",
                                          "shoulder_elv",
                                          "shoulder1_r2",
                                          "shoulder_rot",
                                          "elbow_flexion",
                                          "pro_sup",
                                          "deviation",
                                          "flexion"};

/* Slopes c_1..c_5 of eq. (37) as docs/math.md 5.1 tabulates them (6 digits). */
static const double SLOPES[5] = {-0.242001, 0.102500, 0.178000, -0.049000, 0.396002};

static void test_sizes(void **state)
{
    (void)state;
    const struct {
        const char *v;
        int n, nc, dof, ncoords;
    } want[] = {
        {"constrained", 13, 6, 7, 13}, {"simple", 8, 1, 7, 13}, {"holzbaur", 20, 13, 7, 20}};
    /* the muscles' moving points add 9 coordinates of kinematic-only bodies
     * (DELT2pt2a, DELT2pt2, bicpt; docs/models.md), compiled out: the
     * dynamic system keeps its sizes */
    const int point_coords = 9;
    for (int k = 0; k < 3; ++k) {
        tlbf_model_desc d;
        tlbf_system *sys = load(want[k].v, &d);
        print_message("%-12s n %d, m_C %d, dof %d\n", want[k].v, tlbf_system_n(sys),
                      tlbf_system_nc(sys), tlbf_model_dof(&d));
        assert_int_equal(d.n_coords, want[k].ncoords + point_coords);
        assert_int_equal(tlbf_system_n_kinematic_bodies(sys), 3);
        for (int i = want[k].ncoords; i < d.n_coords; ++i)
            assert_int_equal(tlbf_system_coordinate_of_desc(sys, i), -1);
        assert_int_equal(tlbf_system_n(sys), want[k].n);
        assert_int_equal(tlbf_system_nc(sys), want[k].nc);
        assert_int_equal(tlbf_model_dof(&d), want[k].dof);
        assert_int_equal(tlbf_system_n(sys) - tlbf_system_nc(sys), 7);
        if (k < 2)
            for (int i = 0; i < 13; ++i)
                assert_string_equal(d.coords[i].name, CHAPTER_Q[i]);
        if (k == 1) /* simple: the girdle is compiled out */
            for (int i = 0; i < 5; ++i)
                assert_int_equal(tlbf_system_coordinate_of_desc(sys, i), -1);
        tlbf_system_free(sys);
        tlbf_model_desc_free(&d);
    }
}

static void test_constraint_jacobian(void **state)
{
    (void)state;
    tlbf_model_desc d;
    tlbf_system *sys = load("constrained", &d);
    const int n = 13, m = 6;
    tlbf_state *st;
    tlbf_error err;
    assert_int_equal(tlbf_state_create(sys, &st, &err), 0);
    double q[13], Phi[6 * 13], phi[6];
    /* Phi of (37) is constant: check it at several assembled states */
    for (int s = 0; s < 5; ++s) {
        for (int i = 0; i < n; ++i)
            q[i] = 0.3 * sin(1.7 * i + s) + (i == 6 ? 1.0 : 0.0);
        assert_int_equal(tlbf_state_set_q(sys, st, q, &err), 0);
        assert_int_equal(tlbf_state_assemble(sys, st, &err), 0);
        assert_int_equal(tlbf_constraint_errors(sys, st, phi, &err), 0);
        for (int r = 0; r < m; ++r)
            assert_near(phi[r], 0.0, 1e-12);
        tlbf_state_get_q(sys, st, q);
        for (int i = 0; i < 5; ++i)
            assert_near(q[i], SLOPES[i] * q[6], 2e-6 * fabs(q[6]) + 1e-15);
        assert_near(q[7], -q[5], 1e-14);
        assert_int_equal(tlbf_constraint_jacobian(sys, st, Phi, &err), 0); /* m x n, column-major */
        /* S_p Phi^T = I_6 for the passive set {q1..q5, q8} */
        const int passive[6] = {0, 1, 2, 3, 4, 7};
        for (int a = 0; a < 6; ++a)
            for (int b = 0; b < 6; ++b) {
                double v = Phi[b + passive[a] * m]; /* (S_p Phi^T)_ab = Phi(b, passive a) */
                assert_near(v, (a == b ? 1.0 : 0.0), 1e-12);
            }
        /* the rest of eq. (37): rows 1..5 carry -c_i on q7, row 6 +1 on q6 */
        for (int r = 0; r < m; ++r)
            for (int c = 0; c < n; ++c) {
                double want = 0.0;
                if (c == passive[r])
                    want = 1.0;
                else if (r < 5 && c == 6)
                    want = -SLOPES[r];
                else if (r == 5 && c == 5)
                    want = 1.0;
                assert_near(Phi[r + c * m], want, 2e-6);
            }
    }
    tlbf_state_free(st);
    tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
}

/* --------------------------------------------------------------- CLI */

static int json_int(const char *text, const char *key)
{
    char pat[64];
    snprintf(pat, sizeof pat, "\n  \"%s\": ", key); /* top-level keys (2-space indent) */
    const char *p = strstr(text, pat);
    return p ? atoi(p + strlen(pat)) : -1;
}

static void test_cli_info_and_check(void **state)
{
    (void)state;
    char cmd[8192];
    char *out = NULL;
    snprintf(cmd, sizeof cmd, "'%s' info '%s' --json", tlbf_test_exe(), tlbf_test_source(MODEL));
    assert_int_equal(tlbf_test_run(cmd, &out), 0);
    assert_non_null(out);
    assert_int_equal(json_int(out, "n"), 13);
    assert_int_equal(json_int(out, "constraints"), 6);
    assert_int_equal(json_int(out, "dof"), 7);
    free(out);
    const char *variants[3] = {"constrained", "simple", "holzbaur"};
    for (int k = 0; k < 3; ++k) {
        snprintf(cmd, sizeof cmd, "'%s' check '%s' --variant %s --duration 0.2", tlbf_test_exe(),
                 tlbf_test_source(MODEL), variants[k]);
        int rc = tlbf_test_run(cmd, &out);
        print_message("%s", out ? out : "");
        assert_int_equal(rc, 0);
        assert_non_null(strstr(out, "result: PASS"));
        free(out);
    }
}

/* ---------------------------------------------------- pose differences */

/* The grid of scripts/make_shoulder_model.py (GRID), degrees. */
static const char *const GRID_NAMES[7] = {"elv_angle",     "shoulder_elv", "shoulder_rot",
                                          "elbow_flexion", "pro_sup",      "deviation",
                                          "flexion"};
static const double GRID_VALUES[7][7] = {{-90, -45, 0, 45, 90, 130},
                                         {0, 30, 60, 90, 120, 150, 180},
                                         {-90, -35, 20},
                                         {0, 65, 130},
                                         {-90, 0, 90},
                                         {-10, 0, 12, 25},
                                         {-70, 0, 70}};
static const int GRID_COUNT[7] = {6, 7, 3, 3, 3, 4, 3};

#define N_CMP 7
static const char *const COMPARED[N_CMP] = {"clavicle", "scapula", "humerus",    "ulna",
                                            "radius",   "hand",    "hand/radius"};

typedef struct pose_stats {
    double max_dp[N_CMP], ss_dp[N_CMP], max_da[N_CMP], ss_da[N_CMP];
    long count;
} pose_stats;

typedef struct posed {
    tlbf_model_desc d;
    tlbf_system *sys;
    tlbf_state *st;
    int grid[7]; /* system index of each grid coordinate */
    int body[6];
    double *q;
} posed;

static void posed_open(posed *p, const char *variant)
{
    tlbf_error err;
    p->sys = load(variant, &p->d);
    assert_int_equal(tlbf_state_create(p->sys, &p->st, &err), 0);
    for (int k = 0; k < 7; ++k) {
        p->grid[k] = tlbf_system_find_coordinate(p->sys, GRID_NAMES[k]);
        assert_true(p->grid[k] >= 0);
    }
    for (int b = 0; b < 6; ++b) {
        p->body[b] = tlbf_model_find_body(&p->d, COMPARED[b]);
        assert_true(p->body[b] > 0);
    }
    p->q = calloc((size_t)tlbf_system_n(p->sys), sizeof *p->q);
}

static void posed_close(posed *p)
{
    free(p->q);
    tlbf_state_free(p->st);
    tlbf_system_free(p->sys);
    tlbf_model_desc_free(&p->d);
}

static void posed_set(posed *p, const double *qind, tlbf_sb_transform X[6])
{
    tlbf_error err;
    memset(p->q, 0, (size_t)tlbf_system_n(p->sys) * sizeof *p->q);
    for (int k = 0; k < 7; ++k)
        p->q[p->grid[k]] = qind[k];
    assert_int_equal(tlbf_state_set_q(p->sys, p->st, p->q, &err), 0);
    assert_int_equal(tlbf_state_assemble(p->sys, p->st, &err), 0);
    for (int b = 0; b < 6; ++b)
        assert_int_equal(tlbf_body_pose(p->sys, p->st, p->body[b], &X[b], &err), 0);
}

/* angle of Ra Rb^T (column-major 3x3) */
static double rot_angle(const double *Ra, const double *Rb)
{
    double tr = 0;
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k)
            tr += Ra[i + 3 * k] * Rb[i + 3 * k];
    double c = (tr - 1) / 2;
    return acos(c > 1 ? 1 : c < -1 ? -1 : c);
}

/* pose of B in A: R = Ra^T Rb, p = Ra^T (pb - pa) */
static void relative(const tlbf_sb_transform *A, const tlbf_sb_transform *B, tlbf_sb_transform *out)
{
    for (int i = 0; i < 3; ++i) {
        out->p[i] = 0;
        for (int k = 0; k < 3; ++k)
            out->p[i] += A->R[k + 3 * i] * (B->p[k] - A->p[k]);
        for (int j = 0; j < 3; ++j) {
            double s = 0;
            for (int k = 0; k < 3; ++k)
                s += A->R[k + 3 * i] * B->R[k + 3 * j];
            out->R[i + 3 * j] = s;
        }
    }
}

static void measure(const char *variant, pose_stats *ps)
{
    posed a, h;
    posed_open(&a, variant);
    posed_open(&h, "holzbaur");
    memset(ps, 0, sizeof *ps);
    int idx[7] = {0};
    for (;;) {
        double qind[7];
        for (int k = 0; k < 7; ++k)
            qind[k] = GRID_VALUES[k][idx[k]] * PI / 180.0;
        tlbf_sb_transform Xa[7], Xh[7];
        posed_set(&a, qind, Xa);
        posed_set(&h, qind, Xh);
        relative(&Xa[4], &Xa[5], &Xa[6]);
        relative(&Xh[4], &Xh[5], &Xh[6]);
        for (int b = 0; b < N_CMP; ++b) {
            double dp = 0;
            for (int i = 0; i < 3; ++i)
                dp += (Xa[b].p[i] - Xh[b].p[i]) * (Xa[b].p[i] - Xh[b].p[i]);
            dp = sqrt(dp);
            double da = rot_angle(Xa[b].R, Xh[b].R);
            ps->max_dp[b] = fmax(ps->max_dp[b], dp);
            ps->ss_dp[b] += dp * dp;
            ps->max_da[b] = fmax(ps->max_da[b], da);
            ps->ss_da[b] += da * da;
        }
        ps->count++;
        int k = 0;
        while (k < 7 && ++idx[k] == GRID_COUNT[k])
            idx[k++] = 0;
        if (k == 7) break;
    }
    print_message("%s vs holzbaur over %ld grid poses:\n", variant, ps->count);
    for (int b = 0; b < N_CMP; ++b)
        print_message("  %-11s origin: max %8.2f mm  RMS %8.2f mm   orientation: max %7.2f deg  "
                      "RMS %7.2f deg\n",
                      COMPARED[b], 1000 * ps->max_dp[b], 1000 * sqrt(ps->ss_dp[b] / ps->count),
                      ps->max_da[b] * 180 / PI, sqrt(ps->ss_da[b] / ps->count) * 180 / PI);
    posed_close(&a);
    posed_close(&h);
}

/* docs/models.md, "How far constrained and simple lie from holzbaur":
 * {max origin mm, RMS origin mm, max angle deg, RMS angle deg} per body. */
static const double DOC_CONSTRAINED[N_CMP][4] = {
    {0.00, 0.00, 0.00, 0.00},        /* clavicle */
    {0.00, 0.00, 47.13, 28.35},      /* scapula */
    {29.14, 16.60, 74.39, 47.36},    /* humerus */
    {344.17, 197.74, 74.39, 47.36},  /* ulna */
    {358.42, 200.07, 74.39, 47.36},  /* radius */
    {675.75, 298.80, 100.67, 50.67}, /* hand */
    {0, 0, 0, 0},                    /* hand/radius: filled below */
};
static const double DOC_SIMPLE[N_CMP][4] = {
    {0.00, 0.00, 47.13, 28.35},    /* clavicle */
    {108.93, 66.34, 75.41, 45.76}, /* scapula */
    {88.46, 50.60, 0.00, 0.00},    /* humerus */
    {88.46, 50.60, 0.00, 0.00},    /* ulna */
    {88.46, 50.60, 0.00, 0.00},    /* radius */
    {96.62, 51.09, 26.53, 18.62},  /* hand */
    {0, 0, 0, 0},                  /* hand/radius: filled below */
};
/* hand in the radius frame (the wrist alone), the same for both variants */
static const double DOC_WRIST[4] = {8.17, 6.67, 26.53, 18.62};

static void check_against_doc(const pose_stats *ps, const double doc[N_CMP][4])
{
    for (int b = 0; b < N_CMP; ++b) {
        const double *w = b == N_CMP - 1 ? DOC_WRIST : doc[b];
        double got[4] = {1000 * ps->max_dp[b], 1000 * sqrt(ps->ss_dp[b] / ps->count),
                         ps->max_da[b] * 180 / PI, sqrt(ps->ss_da[b] / ps->count) * 180 / PI};
        for (int k = 0; k < 4; ++k) {
            if (fabs(got[k] - w[k]) > 0.006)
                print_error("%s figure %d: %.4f, docs/models.md says %.2f\n", COMPARED[b], k,
                            got[k], w[k]);
            assert_near(got[k], w[k], 0.006); /* the doc's 2 decimals */
        }
    }
}

static void test_pose_difference_constrained(void **state)
{
    (void)state;
    pose_stats ps;
    measure("constrained", &ps);
    check_against_doc(&ps, DOC_CONSTRAINED);
}

static void test_pose_difference_simple(void **state)
{
    (void)state;
    pose_stats ps;
    measure("simple", &ps);
    check_against_doc(&ps, DOC_SIMPLE);
}

/* The holzbaur variant against Holzbaur's own file: upper_limb.osim read by
 * tlbf's OpenSim reader (masses added so it compiles, as test_system does),
 * the same independent coordinates, every dependent one assembled from the
 * file's couplings. The bodies must coincide: this checks the generator's
 * transcription of every centre, axis, order and slope. Deviation stays on
 * the knots of the proximal_distal_r1 spline, where the file's natural cubic
 * and the model's SimmSpline agree (docs/models.md). */
static void test_holzbaur_matches_upper_limb_osim(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(path, "holzbaur2005_upper_limb/upper_limb.osim");
    tlbf_model_desc od;
    tlbf_notes notes = {0, NULL};
    tlbf_osim_options oo = {0};
    tlbf_error err;
    assert_int_equal(tlbf_model_read_osim(path, &oo, &od, &notes, &err), 0);
    tlbf_notes_free(&notes);
    for (int b = 1; b < od.n_bodies; ++b) {
        if (strstr(od.bodies[b].name, "pt")) continue; /* muscle points: kinematic-only */
        od.bodies[b].mass = 0.5;
        od.bodies[b].inertia[0] = od.bodies[b].inertia[1] = od.bodies[b].inertia[2] = 1e-3;
    }
    tlbf_system *os = NULL;
    int rc = tlbf_system_build(&od, &os, &err);
    if (rc) print_error("%s\n", err.message);
    assert_int_equal(rc, 0);
    tlbf_state *ost;
    assert_int_equal(tlbf_state_create(os, &ost, &err), 0);
    posed h;
    posed_open(&h, "holzbaur");
    const char *names[7] = {"clavicle", "scapula", "humerus", "ulna", "radius", "lunate", "hand"};
    const char *onames[7] = {"clavicle", "scapula", "humerus", "ulna",
                             "radius",   "lunate",  "capitate"};
    int hb[7], ob[7], og[7];
    for (int k = 0; k < 7; ++k) {
        hb[k] = tlbf_model_find_body(&h.d, names[k]);
        ob[k] = tlbf_model_find_body(&od, onames[k]);
        og[k] = tlbf_system_find_coordinate(os, GRID_NAMES[k]);
        assert_true(hb[k] > 0 && ob[k] > 0 && og[k] >= 0);
    }
    const double vals[7][4] = {{-90, 0, 90, 130}, {0, 60, 120, 180}, {-90, 20}, {0, 130},
                               {-90, 90},         {-10, 0, 25},      {-70, 70}};
    const int cnt[7] = {4, 4, 2, 2, 2, 3, 2};
    const int on = tlbf_system_n(os);
    double *oq = calloc((size_t)on, sizeof *oq);
    int idx[7] = {0};
    double worst_p = 0, worst_a = 0;
    long poses = 0;
    for (;;) {
        double qind[7];
        for (int k = 0; k < 7; ++k)
            qind[k] = vals[k][idx[k]] * PI / 180.0;
        tlbf_sb_transform Xh[6];
        posed_set(&h, qind, Xh);
        memset(oq, 0, (size_t)on * sizeof *oq);
        for (int k = 0; k < 7; ++k)
            oq[og[k]] = qind[k];
        assert_int_equal(tlbf_state_set_q(os, ost, oq, &err), 0);
        assert_int_equal(tlbf_state_assemble(os, ost, &err), 0);
        for (int k = 0; k < 7; ++k) {
            tlbf_sb_transform A, B;
            assert_int_equal(tlbf_body_pose(h.sys, h.st, hb[k], &A, &err), 0);
            assert_int_equal(tlbf_body_pose(os, ost, ob[k], &B, &err), 0);
            double dp = 0;
            for (int i = 0; i < 3; ++i)
                dp += (A.p[i] - B.p[i]) * (A.p[i] - B.p[i]);
            worst_p = fmax(worst_p, sqrt(dp));
            /* entrywise (acos of the trace cannot resolve angles below 1e-7) */
            for (int i = 0; i < 9; ++i)
                worst_a = fmax(worst_a, fabs(A.R[i] - B.R[i]));
        }
        poses++;
        int k = 0;
        while (k < 7 && ++idx[k] == cnt[k])
            idx[k++] = 0;
        if (k == 7) break;
    }
    print_message("holzbaur variant vs upper_limb.osim over %ld poses: origins %.2e m, "
                  "rotation entries %.2e\n",
                  poses, worst_p, worst_a);
    /* rotations: the file's 12-digit knots make its "0.5 flexion" spline a
     * slope of 0.5 (1 - 6e-13), which the model writes as 0.5: 4.5e-13 at
     * 70 deg of flexion */
    assert_below(worst_p, 1e-12);
    assert_below(worst_a, 1e-11);
    free(oq);
    posed_close(&h);
    tlbf_state_free(ost);
    tlbf_system_free(os);
    tlbf_model_desc_free(&od);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sizes),
        cmocka_unit_test(test_constraint_jacobian),
        cmocka_unit_test(test_cli_info_and_check),
        cmocka_unit_test(test_pose_difference_constrained),
        cmocka_unit_test(test_pose_difference_simple),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_holzbaur_matches_upper_limb_osim),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, NULL, NULL);
}
