/* test_mujoco_paths.c - MuJoCo (Debian libmujoco-dev 2.2) as the outside
 * reference for tlbf's two path engines on spheres and cylinders
 * (docs/paths.md, "How the engines compare"). The MJCF models are written to
 * a temporary folder by benchmarks/paths/mujoco_rig.c: via sites on two
 * hinged bodies, a cylinder on a hinge axis (planar and helical), a tilted
 * cylinder on a moving arm, a sphere in a great-circle plane, a sphere on a
 * hinged base with a via site and a two-hinge limb. MuJoCo's kinematics
 * (site_xpos, geom_xpos, geom_xmat) give both engines the same ground points
 * and surface poses; lengths must agree to 1e-9 m, moment arms (-ten_J on
 * MuJoCo's side, the unit-tension forces about the hinges on tlbf's) to
 * 1e-8 m, contacts exactly, over 1000-step sweeps of every hinge and random
 * poses, wherever both claim the same geometry (tlbf_mjrig_mujoco_on_quadrant:
 * not a sphere wrapped round MuJoCo's side site although the line clears
 * it; that one difference is checked on its own). MuJoCo itself is checked
 * first: its ten_J is +dl/dq (central differences), and the planar cases
 * give the closed forms. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"

#include "mujoco_rig.h"
#include "tlbf_muscle.h"
#include "tlbf_simbody.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* Both engines (CablePath's length over spheres and cylinders is the
 * closed form between its contact points: measured 1.9e-14 m; its moment
 * arms 1.4e-9 m) */
#define LENGTH_TOL 1e-9
#define MOMENT_ARM_TOL 1e-8
#define SWEEP_STEPS 1000
#define RANDOM_POSES 500

static const double pi = 3.14159265358979323846;

static void open_rig(tlbf_mjrig *r, tlbf_mjrig_case which)
{
    tlbf_error err = {0};
    int rc = tlbf_mjrig_open(r, which, tlbf_test_tmpdir(), &err);
    if (rc) print_error("%s\n", err.message);
    assert_int_equal(rc, 0);
}

/* a fixed-seed generator: every run checks the same poses */
static double uniform(unsigned long long *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return (double)(*s >> 11) / 9007199254740992.0;
}

/* Pose k of a rig's check: SWEEP_STEPS steps of each hinge in turn over its
 * range (the others at mid-range), then RANDOM_POSES random ones. */
static int n_poses(const tlbf_mjrig *r)
{
    return r->n_joints * SWEEP_STEPS + RANDOM_POSES;
}
static void pose_of(const tlbf_mjrig *r, int k, unsigned long long *seed, double *q)
{
    for (int j = 0; j < r->n_joints; ++j)
        q[j] = 0.5 * (r->q_lo[j] + r->q_hi[j]);
    if (k < r->n_joints * SWEEP_STEPS) {
        const int j = k / SWEEP_STEPS, s = k % SWEEP_STEPS;
        q[j] = r->q_lo[j] + (r->q_hi[j] - r->q_lo[j]) * s / (SWEEP_STEPS - 1);
    } else {
        for (int j = 0; j < r->n_joints; ++j)
            q[j] = r->q_lo[j] + (r->q_hi[j] - r->q_lo[j]) * uniform(seed);
    }
}

/* ------------------------------------------------------- MuJoCo itself */

/* ten_J = +dl/dq: MuJoCo's moment arms -ten_J against central differences
 * of ten_length (h = 1e-6 rad: truncation ~1e-13 m, rounding ~1e-10 m). */
static void test_mujoco_moment_arm_is_minus_dl_dq(void **state)
{
    (void)state;
    for (int c = 0; c < TLBF_MJRIG_N_CASES; ++c) {
        tlbf_mjrig r;
        open_rig(&r, c);
        unsigned long long seed = 42 + c;
        for (int k = 0; k < 200; ++k) {
            double q[TLBF_MJRIG_MAX_JOINTS], qh[TLBF_MJRIG_MAX_JOINTS], arm[TLBF_MJRIG_MAX_JOINTS];
            for (int j = 0; j < r.n_joints; ++j)
                q[j] = r.q_lo[j] + (r.q_hi[j] - r.q_lo[j]) * uniform(&seed);
            tlbf_mjrig_set_q(&r, q);
            tlbf_mjrig_mujoco_moment_arms(&r, arm);
            for (int j = 0; j < r.n_joints; ++j) {
                const double h = 1e-6;
                memcpy(qh, q, sizeof q);
                qh[j] = q[j] + h;
                tlbf_mjrig_set_q(&r, qh);
                const double lp = tlbf_mjrig_mujoco_length(&r);
                qh[j] = q[j] - h;
                tlbf_mjrig_set_q(&r, qh);
                const double lm = tlbf_mjrig_mujoco_length(&r);
                assert_near(arm[j], -(lp - lm) / (2 * h), 1e-8);
            }
        }
        tlbf_mjrig_close(&r);
    }
}

/* The planar cases (mujoco_rig.c): origin A = (0, 0.2), insertion B =
 * 0.2 (sin q, -cos q), radius R = 0.03 on the hinge axis, wrap on +x. While
 * the line AB crosses the circle (0.2 sin(|q|/2) < R), and with far_side also
 * for q < 0 where it clears the circle on -x, the path wraps through the
 * angle pi - q - 2 acos(R/0.2) and the moment arm is R; lifted off it is the
 * chord 0.4 cos(q/2) with moment arm 0.2 sin(q/2). An axial offset dz makes
 * the helix sqrt(lp^2 + dz^2), moment arm lp rp / l. */
static void planar_closed_form(double q, double dz, int far_side, double *length,
                               double *moment_arm, int *wrapped)
{
    const double R = 0.03, a = 0.2;
    double lp, rp;
    *wrapped = a * sin(fabs(q) / 2) < R || (far_side && q < 0);
    if (*wrapped) {
        lp = 2 * sqrt(a * a - R * R) + R * (pi - q - 2 * acos(R / a));
        rp = R;
    } else {
        lp = 2 * a * cos(q / 2);
        rp = a * sin(q / 2);
    }
    *length = sqrt(lp * lp + dz * dz);
    *moment_arm = lp * rp / *length;
}

static void check_planar_case(tlbf_mjrig_case which, double dz)
{
    tlbf_mjrig r;
    open_rig(&r, which);
    int n_wrapped = 0;
    for (int s = 0; s < SWEEP_STEPS; ++s) {
        const double q = r.q_lo[0] + (r.q_hi[0] - r.q_lo[0]) * s / (SWEEP_STEPS - 1);
        double l, arm, mj_arm;
        int wrapped;
        planar_closed_form(q, dz, 1, &l, &arm, &wrapped);
        tlbf_mjrig_set_q(&r, &q);
        tlbf_mjrig_mujoco_moment_arms(&r, &mj_arm);
        assert_near(tlbf_mjrig_mujoco_length(&r), l, LENGTH_TOL);
        assert_near(mj_arm, arm, MOMENT_ARM_TOL);
        assert_int_equal(tlbf_mjrig_mujoco_wrapped(&r), wrapped);
        n_wrapped += wrapped;
    }
    /* both regimes covered */
    assert_in_range(n_wrapped, SWEEP_STEPS / 10, SWEEP_STEPS * 9 / 10);
    tlbf_mjrig_close(&r);
}

static void test_mujoco_cylinder_closed_form(void **state)
{
    (void)state;
    check_planar_case(TLBF_MJRIG_CYLINDER_PLANAR, 0);
    check_planar_case(TLBF_MJRIG_CYLINDER_HELIX, 0.07);
}

static void test_mujoco_sphere_great_circle(void **state)
{
    (void)state;
    check_planar_case(TLBF_MJRIG_SPHERE_PLANAR, 0);
}

/* ---------------------------------------------------- the two engines */

typedef struct engine_run {
    tlbf_sb_paths *cable; /* NULL: the analytic engine */
    double point_force[3 * TLBF_MJRIG_MAX_POINTS], wrap_force[6];
    int contact[1];
    tlbf_path_solution sol;
} engine_run;

static void engine_init(engine_run *e, const tlbf_mjrig *r, int cable)
{
    memset(e, 0, sizeof *e);
    e->sol.point_force = e->point_force;
    e->sol.wrap_force = e->wrap_force;
    e->sol.wrap_contact = e->contact;
    if (cable) {
        tlbf_error err = {0};
        int rc = tlbf_sb_paths_create(r->n_wraps, r->n_wraps ? &r->surface : NULL, 1, &r->layout,
                                      &e->cable, &err);
        if (rc) print_error("%s\n", err.message);
        assert_int_equal(rc, 0);
    }
}

static int engine_solve(engine_run *e, tlbf_mjrig *r, tlbf_error *err)
{
    tlbf_mjrig_fill_input(r);
    return e->cable
        ? tlbf_sb_paths_solve(e->cable, 0, &r->in, &e->sol, err)
        : tlbf_wrap_path_solve(r->n_wraps ? &r->surface : NULL, &r->layout, &r->in, &e->sol, err);
}

/* Every pose of every rig: the engine against MuJoCo where both claim the
 * same geometry (tlbf_mjrig_mujoco_on_quadrant); the others are counted and
 * must stay few. A path CablePath cannot solve must be an error naming it
 * (TLBF_ENUMERIC), never a number; those are counted too. Prints the counts
 * and the worst differences. */
static void check_engine(int cable)
{
    for (int c = 0; c < TLBF_MJRIG_N_CASES; ++c) {
        tlbf_mjrig r;
        open_rig(&r, c);
        engine_run e;
        engine_init(&e, &r, cable);
        unsigned long long seed = 7 + c;
        int compared = 0, wrapped = 0, unsolved = 0;
        double worst_l = 0, worst_r = 0;
        for (int k = 0; k < n_poses(&r); ++k) {
            double q[TLBF_MJRIG_MAX_JOINTS], mj[TLBF_MJRIG_MAX_JOINTS], arm[TLBF_MJRIG_MAX_JOINTS];
            pose_of(&r, k, &seed, q);
            tlbf_mjrig_set_q(&r, q);
            if (!tlbf_mjrig_mujoco_on_quadrant(&r, 0)) continue;
            tlbf_error err = {0};
            int rc = engine_solve(&e, &r, &err);
            if (rc && cable) {
                char want[128];
                snprintf(want, sizeof want, "path '%s': CablePath did not converge", r.name);
                if (rc != TLBF_ENUMERIC || !strstr(err.message, want))
                    print_error("%s pose %d: %s\n", r.name, k, err.message);
                assert_int_equal(rc, TLBF_ENUMERIC);
                assert_non_null(strstr(err.message, want));
                ++unsolved;
                continue;
            }
            if (rc) print_error("%s pose %d: %s\n", r.name, k, err.message);
            assert_int_equal(rc, 0);
            tlbf_mjrig_mujoco_moment_arms(&r, mj);
            tlbf_mjrig_moment_arms(&r, &e.sol, arm);
            const double dl = fabs(e.sol.length - tlbf_mjrig_mujoco_length(&r));
            worst_l = dl > worst_l ? dl : worst_l;
            if (dl > LENGTH_TOL) print_error("%s pose %d (q0 %.6f): length\n", r.name, k, q[0]);
            assert_near(e.sol.length, tlbf_mjrig_mujoco_length(&r), LENGTH_TOL);
            for (int j = 0; j < r.n_joints; ++j) {
                const double d = fabs(arm[j] - mj[j]);
                worst_r = d > worst_r ? d : worst_r;
                if (d > MOMENT_ARM_TOL)
                    print_error("%s pose %d (q0 %.6f): moment arm about q%d\n", r.name, k, q[0], j);
                assert_near(arm[j], mj[j], MOMENT_ARM_TOL);
            }
            if (r.n_wraps) {
                assert_int_equal(e.contact[0], tlbf_mjrig_mujoco_wrapped(&r));
                wrapped += e.contact[0];
            }
            ++compared;
        }
        if (e.cable) tlbf_sb_paths_free(e.cable);
        print_message("%s, %s: %d of %d poses compared (%d wrapped, %d unsolved), worst length "
                      "%.2e m, worst moment arm %.2e m\n",
                      cable ? "CablePath" : "analytic", r.name, compared, n_poses(&r), wrapped,
                      unsolved, worst_l, worst_r);
        /* the skipped poses (MuJoCo's side-site-only wraps) are the
         * exception; CablePath, which walks the long wraps, solves them all */
        assert_true(compared >= n_poses(&r) * 9 / 10);
        if (r.n_wraps) assert_in_range(wrapped, compared / 20, compared * 9 / 10);
        tlbf_mjrig_close(&r);
    }
}

static void test_analytic_engine_matches_mujoco(void **state)
{
    (void)state;
    check_engine(0);
}

static void test_cablepath_engine_matches_mujoco(void **state)
{
    (void)state;
    check_engine(1);
}

/* Where the semantics part: the planar sphere case at q = -30 deg, whose
 * straight line clears the sphere on the far side of the side site. MuJoCo
 * wraps it round the side site (the closed form's wrapped path, 33.8 mm
 * longer); the analytic engine, as OpenSim's WrapSphere, leaves it straight.
 * The same geometry on a cylinder wraps in both (checked above to -60 deg). */
static void test_sphere_far_side_is_where_semantics_differ(void **state)
{
    (void)state;
    tlbf_mjrig r;
    open_rig(&r, TLBF_MJRIG_SPHERE_PLANAR);
    const double q = -30 * pi / 180;
    double l_wrap, r_wrap, l_line, r_line, mj_arm, arm;
    int w;
    planar_closed_form(q, 0, 1, &l_wrap, &r_wrap, &w);
    planar_closed_form(q, 0, 0, &l_line, &r_line, &w);
    tlbf_mjrig_set_q(&r, &q);
    assert_int_equal(tlbf_mjrig_mujoco_on_quadrant(&r, 0), 0);
    tlbf_mjrig_mujoco_moment_arms(&r, &mj_arm);
    assert_near(tlbf_mjrig_mujoco_length(&r), l_wrap, LENGTH_TOL);
    assert_near(mj_arm, r_wrap, MOMENT_ARM_TOL);
    engine_run e;
    engine_init(&e, &r, 0);
    tlbf_error err = {0};
    assert_int_equal(engine_solve(&e, &r, &err), 0);
    tlbf_mjrig_moment_arms(&r, &e.sol, &arm);
    assert_int_equal(e.contact[0], 0);
    assert_near(e.sol.length, l_line, LENGTH_TOL);
    assert_near(arm, r_line, MOMENT_ARM_TOL);
    assert_near(l_wrap - l_line, 0.0338, 1e-4);
    tlbf_mjrig_close(&r);
}

/* ---------------------------------------------------------- bad input */

static void test_rig_reports_unwritable_folder(void **state)
{
    (void)state;
    tlbf_mjrig r;
    tlbf_error err = {0};
    char dir[4200], want[4400];
    snprintf(dir, sizeof dir, "%s/no-such-folder", tlbf_test_tmpdir());
    assert_int_equal(tlbf_mjrig_open(&r, TLBF_MJRIG_VIA, dir, &err), TLBF_EIO);
    snprintf(want, sizeof want, "%s/via.xml: cannot write the MJCF model", dir);
    assert_string_equal(err.message, want);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mujoco_moment_arm_is_minus_dl_dq),
        cmocka_unit_test(test_mujoco_cylinder_closed_form),
        cmocka_unit_test(test_mujoco_sphere_great_circle),
        cmocka_unit_test(test_analytic_engine_matches_mujoco),
        cmocka_unit_test(test_cablepath_engine_matches_mujoco),
        cmocka_unit_test(test_sphere_far_side_is_where_semantics_differ),
        cmocka_unit_test(test_rig_reports_unwritable_folder),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
