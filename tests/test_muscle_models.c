/* test_muscle_models.c - the Hill-type musculotendon models of muscles/.
 *
 * References: each curve at the points its source fixes (Thelen 2003's
 * closed forms and eqs. 6-7, OpenSim's Millard curve parameters, the knots of
 * Holzbaur's Schutte splines, OpenSim's Schutte calcFiberVelocity
 * re-implemented here), central finite differences for slopes and for the
 * activation gain, the equilibrium residual, and explicit integration of
 * the fibre-length state to the equilibrium. */
#include "tlbf_test_util.h"
#include "tlbf_muscle.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const double F0 = 1000.0, LOPT = 0.1, LTS = 0.2, VMAX = 10.0;

static tlbf_muscle *make_full(const char *cls, double pen, int n, const char *const *names,
                              const double *vals, const tlbf_function *curves[4])
{
    tlbf_muscle_input in = {0};
    in.name = "m1";
    in.class_name = cls;
    in.source_file = "arm.osim";
    in.source_line = 12;
    in.max_isometric_force = F0;
    in.optimal_fiber_length = LOPT;
    in.tendon_slack_length = LTS;
    in.pennation_angle = pen;
    in.max_contraction_velocity = VMAX;
    in.n_params = n;
    in.param_names = names;
    in.param_values = vals;
    if (curves) {
        in.active_force_length = curves[0];
        in.passive_force_length = curves[1];
        in.tendon_force_length = curves[2];
        in.force_velocity = curves[3];
    }
    tlbf_muscle *m = NULL;
    tlbf_error err = {0};
    int rc = tlbf_muscle_create(&in, &m, &err);
    if (rc != TLBF_OK) print_error("create failed: %s\n", err.message);
    assert_int_equal(rc, TLBF_OK);
    return m;
}

static tlbf_muscle *make(const char *cls, double pen)
{
    return make_full(cls, pen, 0, NULL, NULL, NULL);
}

static tlbf_muscle_eval rigid(const tlbf_muscle *m, double lN, double vN, double a)
{
    tlbf_muscle_eval e;
    tlbf_error err = {0};
    assert_int_equal(tlbf_muscle_eval_rigid(m, LTS + lN * LOPT, vN * VMAX * LOPT, a, &e, &err),
                     TLBF_OK);
    return e;
}

/* Tendon force at a given strain, through the state form (no pennation). */
static double tendon_force(const tlbf_muscle *m, double strain)
{
    tlbf_muscle_eval e;
    tlbf_error err = {0};
    double lce = LOPT;
    assert_int_equal(tlbf_muscle_eval_state(m, lce + LTS * (1.0 + strain), 0.0, 0.5, lce, &e, &err),
                     TLBF_OK);
    assert_near(e.tendon_strain, strain, 1e-12);
    return e.force;
}

/* --------------------------------------------------------- Thelen 2003 */

static void test_thelen_curves(void **state)
{
    (void)state;
    tlbf_muscle *m = make("Thelen2003Muscle", 0.0);
    /* active f_L = exp(-(l-1)^2 / 0.45): 1 at the optimum */
    assert_near(rigid(m, 1.0, 0.0, 1.0).isometric_force, F0, 1e-9);
    const double ls[] = {0.5, 0.8, 1.3, 1.6};
    for (int i = 0; i < 4; i++)
        assert_near(rigid(m, ls[i], 0.0, 1.0).isometric_force,
                    F0 * exp(-(ls[i] - 1) * (ls[i] - 1) / 0.45), 1e-9);
    /* passive: 0 below the optimum, 1 at 1 + FmaxMuscleStrain */
    assert_near(rigid(m, 0.9, 0.0, 0.0).passive_force, 0.0, 0.0);
    assert_near(rigid(m, 1.6, 0.0, 0.0).passive_force, F0, 1e-9);
    assert_near(rigid(m, 1.3, 0.0, 0.0).passive_force,
                F0 * (exp(5.0 * 0.3 / 0.6) - 1) / (exp(5.0) - 1), 1e-9);
    /* tendon: 1 at FmaxTendonStrain, 0.33 at the end of the toe, 0 when slack */
    double e3 = exp(3.0), etoe = 99 * 0.033 * e3 / (166 * e3 - 67);
    assert_near(etoe / 0.033, 0.609, 1e-3); /* the paper's rounded value */
    assert_near(tendon_force(m, 0.033), F0, 1e-9);
    assert_near(tendon_force(m, etoe), 0.33 * F0, 1e-9);
    assert_near(tendon_force(m, -0.01), 0.0, 0.0);
    tlbf_muscle_free(m);
}

/* Thelen's eqs. 6-7 give velocity as a function of force; the model's
 * force at a velocity must give that velocity back. */
static double thelen_eq6(double a, double fl, double F, double af, double flen)
{
    double b = F <= a * fl ? a * fl + F / af : (2 + 2 / af) * (a * fl * flen - F) / (flen - 1);
    return (0.25 + 0.75 * a) * (F - a * fl) / b;
}

static void test_thelen_force_velocity(void **state)
{
    (void)state;
    tlbf_muscle *m = make("Thelen2003Muscle", 0.0);
    const double lN = 1.1, fl = exp(-0.01 / 0.45);
    assert_near(rigid(m, lN, 0.0, 1.0).active_gain, F0 * fl, 1e-9); /* fV(0) = 1 */
    assert_near(rigid(m, lN, -1.0, 1.0).active_gain, 0.0, 1e-9);    /* fV(-1) = 0 */
    const double vs[] = {-0.9, -0.5, -0.1, 0.02, 0.1, 0.3};
    for (int i = 0; i < 6; i++) {
        double F = rigid(m, lN, vs[i], 1.0).active_gain / F0;
        assert_near(thelen_eq6(1.0, fl, F, 0.25, 1.8), vs[i], 1e-12);
    }
    /* the linear extrapolation starts where f_V = 0.95 Flen */
    double w_thr = thelen_eq6(1.0, 1.0, 0.95 * 1.8, 0.25, 1.8);
    assert_near(rigid(m, 1.0, w_thr, 1.0).active_gain, 0.95 * 1.8 * F0, 1e-8);
    double h = 1e-6,
           s_left =
               (rigid(m, 1.0, w_thr, 1.0).active_gain - rigid(m, 1.0, w_thr - h, 1.0).active_gain) /
        h;
    double s_right = (rigid(m, 1.0, w_thr + 2 * h, 1.0).active_gain -
                      rigid(m, 1.0, w_thr + h, 1.0).active_gain) /
        h;
    assert_near_rel(s_right, s_left, 1e-4, 1.0); /* C1 at the threshold */
    /* towards large lengthening f_V approaches Flen from below before it */
    assert_below(rigid(m, 1.0, 0.9 * w_thr, 1.0).active_gain, 1.8 * F0);
    tlbf_muscle_free(m);
}

/* -------------------------------------------------------- Millard 2012 */

static double fd_iso(const tlbf_muscle *m, double lN)
{
    double h = 1e-6;
    return (rigid(m, lN + h, 0, 1).isometric_force - rigid(m, lN - h, 0, 1).isometric_force) /
        (2 * h);
}

static void test_millard_curves(void **state)
{
    (void)state;
    tlbf_muscle *m = make("Millard2012EquilibriumMuscle", 0.0);
    /* ActiveForceLengthCurve: 1 and flat at the optimum, minimum_value 0.1 at
     * min_norm_active_fiber_length 0.4441 and max 1.8123, flat beyond */
    assert_near(rigid(m, 1.0, 0, 1).isometric_force, F0, 1e-9);
    assert_near(fd_iso(m, 1.0), 0.0, 1e-5);
    assert_near(rigid(m, 0.4441, 0, 1).isometric_force, 0.1 * F0, 1e-9);
    assert_near(rigid(m, 1.8123, 0, 1).isometric_force, 0.1 * F0, 1e-9);
    assert_near(rigid(m, 2.2, 0, 1).isometric_force, 0.1 * F0, 1e-9);
    /* the shallow ascending limb has slope 0.8616 near the plateau's start */
    double xs = 1.0 - 0.0259, x1s = 0.6259 + 0.5 * (xs - 0.6259);
    assert_near(fd_iso(m, x1s) / F0, 0.8616, 1e-6);
    /* FiberForceLengthCurve: 0 at strain 0, 1 at strain 0.7 with slope 2/0.7 */
    assert_near(rigid(m, 1.0, 0, 0).passive_force, 0.0, 1e-12);
    assert_near(rigid(m, 1.7, 0, 0).passive_force, F0, 1e-9);
    double h = 1e-6;
    double kiso = (rigid(m, 1.7, 0, 0).passive_force - rigid(m, 1.7 - h, 0, 0).passive_force) / h;
    assert_near_rel(kiso / F0, 2.0 / 0.7, 1e-5, 1.0);
    /* TendonForceLengthCurve: 1 at strain 0.049 with slope 1.375/0.049,
     * 2/3 at the end of the toe */
    assert_near(tendon_force(m, 0.049), F0, 1e-9);
    assert_near(tendon_force(m, 0.0), 0.0, 1e-12);
    double kt = 1.375 / 0.049, etoe = (2.0 / 3.0 - 1.0) / kt + 0.049;
    assert_near(tendon_force(m, etoe), 2.0 / 3.0 * F0, 1e-9);
    double kfd = (tendon_force(m, 0.049 + h) - tendon_force(m, 0.049 - h)) / (2 * h);
    assert_near_rel(kfd / F0, kt, 1e-6, 1.0);
    /* ForceVelocityCurve: 0 at -1, 1 at 0 with slope 5, 1.4 at +1 */
    assert_near(rigid(m, 1.0, -1.0, 1).active_gain, 0.0, 1e-9);
    assert_near(rigid(m, 1.0, 0.0, 1).active_gain, F0, 1e-9);
    assert_near(rigid(m, 1.0, 1.0, 1).active_gain, 1.4 * F0, 1e-9);
    assert_near(rigid(m, 1.0, 3.0, 1).active_gain, 1.4 * F0, 1e-9);
    double s0 = (rigid(m, 1.0, h, 1).active_gain - rigid(m, 1.0, -h, 1).active_gain) / (2 * h);
    assert_near_rel(s0 / F0, 5.0, 1e-6, 1.0);
    /* the fibre damping 0.1 adds beta v to the passive part */
    assert_near(rigid(m, 1.0, 0.5, 0).passive_force, F0 * 0.1 * 0.5, 1e-9);
    tlbf_muscle_free(m);
}

static void test_millard_parameters_and_smoothness(void **state)
{
    (void)state;
    const char *names[] = {"ActiveForceLengthCurve.minimum_value",
                           "TendonForceLengthCurve.strain_at_one_norm_force"};
    const double vals[] = {0.0, 0.04};
    tlbf_muscle *m = make_full("Millard2012EquilibriumMuscle", 0.0, 2, names, vals, NULL);
    assert_near(rigid(m, 0.4441, 0, 1).isometric_force, 0.0, 1e-9);
    assert_near(tendon_force(m, 0.04), F0, 1e-9);
    /* C1 across every segment join of the active curve: one-sided slopes agree */
    const double h = 1e-7;
    for (double x = 0.45; x < 1.8; x += 0.0137) {
        double l = (rigid(m, x, 0, 1).isometric_force - rigid(m, x - h, 0, 1).isometric_force) / h;
        double r = (rigid(m, x + h, 0, 1).isometric_force - rigid(m, x, 0, 1).isometric_force) / h;
        assert_near(l, r, 1e-3 * F0);
    }
    tlbf_muscle_free(m);
}

/* -------------------------------------------------------- Schutte 1993 */

/* Holzbaur's <defaults> curves (docs/muscles.md; NOTES sec. 4). */
static const double afl_x[] = {-35,     0,       0.401,   0.402, 0.4035, 0.52725,
                               0.62875, 0.71875, 0.86125, 1.045, 1.2175, 1.43875,
                               1.61875, 1.62,    1.621,   2.2,   35};
static const double afl_y[] = {0,        0,    0,        0, 0, 0.226667, 0.636667, 0.856667, 0.95,
                               0.993333, 0.77, 0.246667, 0, 0, 0,        0,        0};
static const double pfl_x[] = {-35,  0.998, 0.999, 1.15,   1.25,   1.35, 1.45,
                               1.55, 1.65,  1.75,  1.7501, 1.7502, 35};
static const double pfl_y[] = {0, 0, 0, 0, 0.035, 0.12, 0.26, 0.55, 1.17, 2, 2, 2, 2};
static const double tfl_x[] = {-10,     -0.002,  -0.001,  0,       0.00131, 0.00281,
                               0.00431, 0.00581, 0.00731, 0.00881, 0.0103,  0.0118,
                               0.0123,  9.2,     9.201,   9.202,   20};
static const double tfl_y[] = {0,     0,     0,     0,     0.0108, 0.0257, 0.0435, 0.0652, 0.0915,
                               0.123, 0.161, 0.208, 0.227, 345,    345,    345,    345};

static tlbf_function spline(int n, const double *x, const double *y)
{
    tlbf_function f = {
        TLBF_FN_NATURAL_CUBIC_SPLINE, 1, n, (double *)x, (double *)y, NULL, 1.0, NULL};
    tlbf_function out;
    tlbf_error err = {0};
    assert_int_equal(tlbf_function_copy(&out, &f, &err), TLBF_OK);
    assert_int_equal(tlbf_function_prepare(&out, &err), TLBF_OK);
    return out;
}

static tlbf_muscle *make_schutte(double vmax)
{
    tlbf_function a = spline(17, afl_x, afl_y), p = spline(13, pfl_x, pfl_y);
    tlbf_function t = spline(17, tfl_x, tfl_y);
    const tlbf_function *curves[4] = {&a, &p, &t, NULL};
    tlbf_muscle_input in = {"DELT1",
                            "Schutte1993Muscle",
                            "upper_limb.osim",
                            7,
                            F0,
                            LOPT,
                            LTS,
                            0.0,
                            vmax,
                            0,
                            NULL,
                            NULL,
                            curves[0],
                            curves[1],
                            curves[2],
                            NULL};
    tlbf_muscle *m = NULL;
    tlbf_error err = {0};
    assert_int_equal(tlbf_muscle_create(&in, &m, &err), TLBF_OK);
    tlbf_function_free(&a);
    tlbf_function_free(&p);
    tlbf_function_free(&t);
    return m;
}

/* OpenSim's Schutte1993Muscle_Deprecated::calcFiberVelocity, restated. */
static double schutte_opensim_velocity(double a, double fl, double F, double d)
{
    const double kv = 0.15, slope_k = 0.13, fmax = 1.4;
    if (F < -d) return F / d;
    if (F < a * fl) {
        double c = kv * (F - a * fl) / d, b = -kv * (F / kv + a * fl + d) / d;
        return (-b - sqrt(b * b - 4 * c)) / 2.0;
    }
    double c = -(slope_k * kv / (d * (kv + 1))) * (F - a * fl);
    double b = -(F / d - fmax * a * fl / d - slope_k * kv / (kv + 1));
    return (-b + sqrt(b * b - 4 * c)) / 2.0;
}

static void test_schutte_curves(void **state)
{
    (void)state;
    tlbf_muscle *m = make_schutte(0.0); /* Holzbaur's files say max_contraction_velocity 0 */
    for (int i = 0; i < 17; i++)
        if (afl_x[i] > 0.2 && afl_x[i] < 3.0)
            assert_near(rigid(m, afl_x[i], 0, 1).isometric_force, F0 * afl_y[i], 1e-9);
    for (int i = 1; i < 12; i++)
        assert_near(rigid(m, pfl_x[i], 0, 0).passive_force, F0 * pfl_y[i], 1e-9);
    for (int i = 3; i < 13; i++)
        assert_near(tendon_force(m, tfl_x[i]), F0 * tfl_y[i], 1e-9);
    assert_near(tendon_force(m, -0.01), 0.0, 0.0); /* slack tendon: no force */
    /* velocity is normalised by l_opt / time_scale (0.1 s), not by
     * max_contraction_velocity: rigid at v m/s has vN = v 0.1 / l_opt */
    tlbf_error err = {0};
    tlbf_muscle_eval e;
    const double lN = 1.045, fl = 0.993333, d = 0.1;
    const double vs[] = {-0.08, -0.03, 0.0, 0.02, 0.1};
    for (int i = 0; i < 5; i++) {
        assert_int_equal(tlbf_muscle_eval_rigid(m, LTS + lN * LOPT, vs[i], 0.7, &e, &err), TLBF_OK);
        double vN = vs[i] * 0.1 / LOPT, fpe = rigid(m, lN, 0, 0).passive_force / F0;
        double F_vdep = (e.force / F0) - fpe; /* a f_L f_V + d v */
        assert_near(schutte_opensim_velocity(0.7, fl, F_vdep, d), vN, 1e-10);
    }
    tlbf_muscle_free(m);
    /* max_contraction_velocity plays no part: 0 and 10 give the same forces */
    tlbf_muscle *m0 = make_schutte(0.0), *m10 = make_schutte(10.0);
    tlbf_muscle_eval e0, e10;
    assert_int_equal(tlbf_muscle_eval_equilibrium(m0, 0.31, 0.05, 0.4, &e0, &err), TLBF_OK);
    assert_int_equal(tlbf_muscle_eval_equilibrium(m10, 0.31, 0.05, 0.4, &e10, &err), TLBF_OK);
    assert_near(e0.force, e10.force, 0.0);
    tlbf_muscle_free(m0);
    tlbf_muscle_free(m10);
}

static void test_schutte_default_curves(void **state)
{
    (void)state;
    /* without curves in the input: OpenSim's own defaults, the exponential
     * passive curve exp(8 (l - 1)) / e^4 (1 at l = 1.5) */
    tlbf_muscle *m = make("Schutte1993Muscle_Deprecated", 0.0);
    assert_near(rigid(m, 1.5, 0, 0).passive_force, F0, 1e-9);
    assert_near(rigid(m, 1.2, 0, 0).passive_force, F0 * exp(8 * 0.2) / exp(4.0), 1e-9);
    assert_near(rigid(m, 1.045, 0, 1).isometric_force, 0.993333 * F0, 1e-9);
    tlbf_muscle_free(m);
}

/* ---------------------------------------------------- Zajac, actuators */

static void test_zajac_and_path_actuator(void **state)
{
    (void)state;
    tlbf_muscle *m = make("Zajac1989", 0.0);
    assert_near(rigid(m, 1.0, 0, 1).isometric_force, F0, 1e-9);
    assert_near(rigid(m, 0.75, 0, 1).isometric_force, 0.75 * F0, 1e-9); /* 1 - (0.25/0.5)^2 */
    assert_near(rigid(m, 1.5, 0, 1).isometric_force, 0.0, 1e-9);
    assert_near(rigid(m, 1.5, 0, 0).passive_force, F0, 1e-9);
    assert_near(rigid(m, 1.0, -1.0, 1).active_gain, 0.0, 1e-9);
    assert_near(rigid(m, 1.0, -0.5, 1).active_gain, F0 * 0.5 / (1 + 0.5 / 0.25), 1e-9);
    assert_below(rigid(m, 1.0, 50.0, 1).active_gain, 1.8 * F0);
    assert_near(rigid(m, 1.0, 50.0, 1).active_gain, 1.8 * F0, 0.01 * F0);
    double h = 1e-7; /* C1 at v = 0: both sides have Hill's slope 1 + 1/Af = 5 */
    double l = (rigid(m, 1, 0, 1).active_gain - rigid(m, 1, -h, 1).active_gain) / h;
    double r = (rigid(m, 1, h, 1).active_gain - rigid(m, 1, 0, 1).active_gain) / h;
    assert_near(l / F0, 5.0, 1e-5);
    assert_near(r / F0, 5.0, 1e-5);
    tlbf_muscle_free(m);

    tlbf_muscle *p = make("PathActuator", 0.0);
    tlbf_muscle_eval e = rigid(p, 1.0, 0.3, 0.25);
    assert_near(e.force, 0.25 * F0, 0.0);
    assert_near(e.active_gain, F0, 0.0);
    assert_near(e.passive_force, 0.0, 0.0);
    assert_near(tlbf_muscle_activation_rate(p, 1.0, 0.0), 0.0, 0.0);
    tlbf_muscle_free(p);
}

/* --------------------------------------------- identities and solvers */

static const char *const all_models[] = {"Thelen2003Muscle", "Millard2012EquilibriumMuscle",
                                         "Schutte1993Muscle", "Zajac1989"};

static void test_rigid_linear_in_activation(void **state)
{
    (void)state;
    for (int k = 0; k < 4; k++) {
        tlbf_muscle *m = make(all_models[k], 0.3);
        const double ls[] = {0.7, 1.0, 1.25}, vs[] = {-0.4, 0.0, 0.3}, as[] = {0.1, 0.5, 0.9};
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                for (int q = 0; q < 3; q++) {
                    tlbf_muscle_eval e = rigid(m, ls[i], vs[j], as[q]);
                    assert_near(e.force, e.active_gain * as[q] + e.passive_force, 1e-12 * F0);
                    double h = 1e-5;
                    double fd = (rigid(m, ls[i], vs[j], as[q] + h).force -
                                 rigid(m, ls[i], vs[j], as[q] - h).force) /
                        (2 * h);
                    assert_near(e.active_gain, fd, 1e-7 * F0);
                    assert_near(e.passive_force, rigid(m, ls[i], vs[j], 0.0).force, 1e-12 * F0);
                }
        tlbf_muscle_free(m);
    }
}

static void test_equilibrium_residual_and_gain(void **state)
{
    (void)state;
    tlbf_error err = {0};
    for (int k = 0; k < 4; k++) {
        tlbf_muscle *m = make(all_models[k], 0.25);
        for (double lmt = LTS + 0.05; lmt <= LTS + 0.19; lmt += 0.01)
            for (double a = 0.0; a <= 1.0; a += 0.125)
                for (int iv = -1; iv <= 1; iv++) {
                    double vmt = 0.1 * iv;
                    tlbf_muscle_eval e;
                    assert_int_equal(tlbf_muscle_eval_equilibrium(m, lmt, vmt, a, &e, &err),
                                     TLBF_OK);
                    assert_below(fabs(e.residual), 1e-9 * F0);
                    assert_near(e.tendon_length + e.fiber_length * cos(e.pennation), lmt, 1e-12);
                    if (a < 0.1 || a > 0.9) continue;
                    tlbf_muscle_eval ep, em;
                    const double h = 1e-6;
                    assert_int_equal(tlbf_muscle_eval_equilibrium(m, lmt, vmt, a + h, &ep, &err),
                                     0);
                    assert_int_equal(tlbf_muscle_eval_equilibrium(m, lmt, vmt, a - h, &em, &err),
                                     0);
                    assert_near(e.active_gain, (ep.force - em.force) / (2 * h), 1e-5 * F0);
                }
        tlbf_muscle_free(m);
    }
}

static double state_velocity(const tlbf_muscle *m, double lmt, double a, double l)
{
    tlbf_muscle_eval s;
    tlbf_error err = {0};
    int rc = tlbf_muscle_eval_state(m, lmt, 0.0, a, l, &s, &err);
    if (rc) print_error("at l = %.17g: %s\n", l, err.message);
    assert_int_equal(rc, TLBF_OK);
    return s.fiber_velocity;
}

/* The fibre-length state, integrated with the velocity eval_state gives,
 * settles on the equilibrium fibre length (isometric, constant activation). */
static void test_state_integrates_to_equilibrium(void **state)
{
    (void)state;
    tlbf_error err = {0};
    for (int k = 0; k < 4; k++) {
        tlbf_muscle *m = make(all_models[k], 0.2);
        const double lmt = LTS + 0.105, a = 0.6;
        tlbf_muscle_eval eq, s;
        assert_int_equal(tlbf_muscle_eval_equilibrium(m, lmt, 0.0, a, &eq, &err), TLBF_OK);
        /* at the equilibrium the state form's velocity vanishes */
        int rc = tlbf_muscle_eval_state(m, lmt, 0.0, a, eq.fiber_length, &s, &err);
        if (rc) print_error("%s: %s\n", all_models[k], err.message);
        assert_int_equal(rc, 0);
        assert_near(s.fiber_velocity, 0.0, 1e-9);
        assert_near(s.force, eq.force, 1e-9 * F0);
        /* start 1 mm off and integrate with classical RK4 */
        double l = eq.fiber_length + 0.001, dt = 4e-5;
        for (int step = 0; step < 20000; step++) {
            double k1 = state_velocity(m, lmt, a, l);
            double k2 = state_velocity(m, lmt, a, l + 0.5 * dt * k1);
            double k3 = state_velocity(m, lmt, a, l + 0.5 * dt * k2);
            double k4 = state_velocity(m, lmt, a, l + dt * k3);
            l += dt * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0;
        }
        assert_near(l, eq.fiber_length, 1e-7);
        tlbf_muscle_free(m);
    }
}

static void test_activation_dynamics(void **state)
{
    (void)state;
    tlbf_muscle *t = make("Thelen2003Muscle", 0.0), *mi = make("Millard2012EquilibriumMuscle", 0.0);
    tlbf_muscle *s = make_schutte(0.0), *z = make("Zajac1989", 0.0);
    /* Thelen: tau_act (0.5 + 1.5 a) rising, tau_deact / (0.5 + 1.5 a) falling */
    assert_near(tlbf_muscle_activation_rate(t, 1.0, 0.5), 0.5 / (0.015 * 1.25), 1e-12);
    assert_near(tlbf_muscle_activation_rate(t, 0.0, 0.5), -0.49 / (0.050 / 1.25), 1e-12);
    assert_near(tlbf_muscle_activation_rate(mi, 1.0, 0.5), 0.5 / (0.010 * 1.25), 1e-12);
    assert_near(tlbf_muscle_activation_rate(mi, 0.0, 0.5), -0.5 / (0.040 / 1.25), 1e-12);
    /* Schutte: (u - a)(activation1 u + activation2) / time_scale rising */
    assert_near(tlbf_muscle_activation_rate(s, 1.0, 0.2), 0.8 * (7.667 + 1.459854) / 0.1, 1e-9);
    assert_near(tlbf_muscle_activation_rate(s, 0.0, 0.2), -0.2 * 1.459854 / 0.1, 1e-12);
    /* Zajac: u = 1 from a = 0 is first order with tau_act: a(t) = 1 - e^{-t/tau} */
    double a = 0.0, dt = 1e-5;
    for (int i = 0; i < 1500; i++) { /* Heun's method */
        double k1 = tlbf_muscle_activation_rate(z, 1.0, a);
        double k2 = tlbf_muscle_activation_rate(z, 1.0, a + dt * k1);
        a += 0.5 * dt * (k1 + k2);
    }
    assert_near(a, 1.0 - exp(-0.015 / 0.015), 1e-7);
    tlbf_muscle_free(t);
    tlbf_muscle_free(mi);
    tlbf_muscle_free(s);
    tlbf_muscle_free(z);
}

/* No fibre-tendon equilibrium exists when the musculotendon unit is shorter
 * than its tendon's slack length (the fibre still pulls) or shortens faster
 * than the fibre can: the solution comes back with its residual, which says
 * so. */
static void test_equilibrium_without_solution(void **state)
{
    (void)state;
    tlbf_muscle *m = make("Thelen2003Muscle", 0.2);
    tlbf_muscle_eval e;
    tlbf_error err = {0};
    assert_int_equal(tlbf_muscle_eval_equilibrium(m, 0.9 * LTS, 0.0, 0.5, &e, &err), TLBF_OK);
    assert_near(e.force, 0.0, 0.0);
    assert_true(e.residual > 0.0);
    assert_true(e.fiber_length > 0.0 && e.tendon_length > 0.0);
    assert_int_equal(tlbf_muscle_eval_equilibrium(m, LTS + LOPT, 0.0, 0.5, &e, &err), TLBF_OK);
    assert_below(fabs(e.residual), 1e-9 * F0);
    tlbf_muscle_free(m);
}

static void test_classes_and_description(void **state)
{
    (void)state;
    const char *yes[] = {"Thelen2003Muscle",
                         "Thelen2003Muscle_Deprecated",
                         "Schutte1993Muscle",
                         "Schutte1993Muscle_Deprecated",
                         "Millard2012EquilibriumMuscle",
                         "Zajac1989",
                         "PathActuator"};
    for (int i = 0; i < 7; i++)
        assert_int_equal(tlbf_muscle_class_supported(yes[i]), 1);
    assert_int_equal(tlbf_muscle_class_supported("Delp1990Muscle"), 0);
    assert_int_equal(tlbf_muscle_class_supported(NULL), 0);
    tlbf_muscle *m = make("Thelen2003Muscle", 0.0);
    char buf[1024];
    int n = tlbf_muscle_describe(m, buf, sizeof buf);
    assert_int_equal(n, (int)strlen(buf));
    assert_string_equal(buf,
                        "Thelen2003Muscle: max_isometric_force 1000 N, optimal_fiber_length "
                        "0.1 m, tendon_slack_length 0.2 m, pennation_angle 0 rad, "
                        "max_contraction_velocity 10 l_opt/s, activation_time_constant "
                        "0.015 s, deactivation_time_constant 0.05 s, FmaxTendonStrain 0.033, "
                        "FmaxMuscleStrain 0.6, KshapePassive 5, Af 0.25, Flen 1.8, "
                        "KshapeActive 0.45, fv_linear_extrap_threshold 0.95, "
                        "minimum_activation 0.01");
    char small[16];
    assert_int_equal(tlbf_muscle_describe(m, small, sizeof small), n);
    assert_string_equal(small, "Thelen2003Muscl");
    tlbf_muscle_free(m);
}

/* ------------------------------------------------------------ bad input */

static void expect_create_error(tlbf_muscle_input in, int code, const char *message)
{
    tlbf_muscle *m = (tlbf_muscle *)&in; /* must be reset to NULL */
    tlbf_error err = {0};
    int rc = tlbf_muscle_create(&in, &m, &err);
    assert_int_equal(rc, code);
    assert_null(m);
    assert_string_equal(err.message, message);
}

static void test_bad_input(void **state)
{
    (void)state;
    tlbf_muscle_input in = {"BIClong",    "Thelen2003Muscle",
                            "arm26.osim", 812,
                            624.3,        0.1157,
                            0.2723,       0.0,
                            10.0,         0,
                            NULL,         NULL,
                            NULL,         NULL,
                            NULL,         NULL};
    tlbf_muscle_input b = in;
    b.max_isometric_force = 0.0;
    expect_create_error(b, TLBF_EINVAL,
                        "muscle 'BIClong' (arm26.osim:812): max_isometric_force must be "
                        "positive, not 0");
    b = in;
    b.optimal_fiber_length = 0.0;
    expect_create_error(b, TLBF_EINVAL,
                        "muscle 'BIClong' (arm26.osim:812): optimal_fiber_length must be "
                        "positive, not 0");
    b = in;
    b.tendon_slack_length = -0.01;
    expect_create_error(b, TLBF_EINVAL,
                        "muscle 'BIClong' (arm26.osim:812): tendon_slack_length must be zero or "
                        "positive, not -0.01");
    b = in;
    b.optimal_fiber_length = NAN;
    expect_create_error(b, TLBF_EINVAL,
                        "muscle 'BIClong' (arm26.osim:812): optimal_fiber_length must be a "
                        "finite number, not nan");
    b = in;
    b.pennation_angle = 1.5707963267948966;
    expect_create_error(b, TLBF_EINVAL,
                        "muscle 'BIClong' (arm26.osim:812): pennation_angle must be in [0, pi/2) "
                        "rad, not 1.5708");
    b = in;
    b.class_name = "Foo";
    expect_create_error(b, TLBF_EUNSUPPORTED,
                        "muscle 'BIClong' (arm26.osim:812): class 'Foo' is not modelled by tlbf "
                        "(Thelen2003Muscle, Schutte1993Muscle, Millard2012EquilibriumMuscle, "
                        "Zajac1989, PathActuator)");
    const char *names[] = {"FmaxTendonStrain"};
    const double inf[] = {INFINITY}, zero[] = {0.0};
    b = in;
    b.n_params = 1;
    b.param_names = names;
    b.param_values = inf;
    expect_create_error(b, TLBF_EINVAL,
                        "muscle 'BIClong' (arm26.osim:812): FmaxTendonStrain must be a finite "
                        "number, not inf");
    b.param_values = zero;
    expect_create_error(b, TLBF_EINVAL,
                        "muscle 'BIClong' (arm26.osim:812): FmaxTendonStrain must be positive, "
                        "not 0");
    b = in;
    b.max_contraction_velocity = 0.0;
    expect_create_error(b, TLBF_EINVAL,
                        "muscle 'BIClong' (arm26.osim:812): max_contraction_velocity must be "
                        "positive, not 0");
    b = in;
    b.source_line = 0;
    b.source_file = "";
    b.max_isometric_force = -5;
    expect_create_error(b, TLBF_EINVAL,
                        "muscle 'BIClong': max_isometric_force must be positive, not -5");

    /* a curve with a NaN knot value */
    const double kx[] = {0.0, 1.0, 2.0}, ky[] = {0.0, NAN, 0.0};
    tlbf_function bad = {
        TLBF_FN_NATURAL_CUBIC_SPLINE, 1, 3, (double *)kx, (double *)ky, NULL, 1.0, NULL};
    b = in;
    b.active_force_length = &bad;
    expect_create_error(b, TLBF_ENUMERIC,
                        "muscle 'BIClong' (arm26.osim:812): active force-length curve: "
                        "natural_cubic_spline function: y[1] is nan (not finite)");

    /* an elastic tendon of zero slack length, and a rigid one too short */
    b = in;
    b.tendon_slack_length = 0.0;
    tlbf_muscle *m = NULL;
    tlbf_error err = {0};
    assert_int_equal(tlbf_muscle_create(&b, &m, &err), TLBF_OK);
    tlbf_muscle_eval e;
    assert_int_equal(tlbf_muscle_eval_equilibrium(m, 0.3, 0, 0.5, &e, &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "muscle 'BIClong' (arm26.osim:812): an elastic tendon needs "
                        "a positive tendon_slack_length, not 0");
    assert_int_equal(tlbf_muscle_eval_rigid(m, 0.1, 0, 0.5, &e, &err), TLBF_OK);
    tlbf_muscle_free(m);
    assert_int_equal(tlbf_muscle_create(&in, &m, &err), TLBF_OK);
    assert_int_equal(tlbf_muscle_eval_rigid(m, 0.25, 0, 0.5, &e, &err), TLBF_ENUMERIC);
    assert_string_equal(err.message,
                        "muscle 'BIClong' (arm26.osim:812): musculotendon length leaves the fibre "
                        "-0.0223 m along the tendon (tendon slack length 0.2723 m): a fibre "
                        "needs a positive length");
    assert_int_equal(tlbf_muscle_eval_rigid(m, NAN, 0, 0.5, &e, &err), TLBF_EINVAL);
    assert_int_equal(tlbf_muscle_eval_state(m, 0.4, 0, 0.5, 0.0, &e, &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "muscle 'BIClong' (arm26.osim:812): fibre length 0 m must "
                        "exceed the muscle's width 0 m");
    tlbf_muscle_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_thelen_curves),
        cmocka_unit_test(test_thelen_force_velocity),
        cmocka_unit_test(test_millard_curves),
        cmocka_unit_test(test_millard_parameters_and_smoothness),
        cmocka_unit_test(test_schutte_curves),
        cmocka_unit_test(test_schutte_default_curves),
        cmocka_unit_test(test_zajac_and_path_actuator),
        cmocka_unit_test(test_rigid_linear_in_activation),
        cmocka_unit_test(test_equilibrium_residual_and_gain),
        cmocka_unit_test(test_state_integrates_to_equilibrium),
        cmocka_unit_test(test_activation_dynamics),
        cmocka_unit_test(test_equilibrium_without_solution),
        cmocka_unit_test(test_classes_and_description),
        cmocka_unit_test(test_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
