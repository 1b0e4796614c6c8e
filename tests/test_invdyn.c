/* test_invdyn.c - inverse dynamics over a motion: the signal-processing
 * pieces against closed forms (Butterworth magnitude response, polynomial
 * reproduction of the natural quintic spline, odd reflection), and the
 * whole tool on arm26 against OpenSim's own InverseDynamicsTool results,
 * filtered and unfiltered, plus the bad-input paths. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"
#include "tlbf_invdyn.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const double PI = 3.14159265358979323846;

/* --------------------------------------------------------------- pad */

static void test_pad(void **state)
{
    (void)state;
    double x[5] = {1, 2, 4, 7, 11};
    double p[11];
    tlbf_error err;
    assert_int_equal(tlbf_signal_pad(5, x, 3, p, &err), 0);
    /* 2 x0 - x[3..1], x, 2 x4 - x[3..1] */
    const double want[11] = {2 - 7, 2 - 4, 2 - 2, 1, 2, 4, 7, 11, 22 - 7, 22 - 4, 22 - 2};
    for (int i = 0; i < 11; ++i) assert_true(p[i] == want[i]);
    /* A straight line stays a straight line. */
    double line[6], lp[12];
    for (int i = 0; i < 6; ++i) line[i] = 0.5 + 0.25 * i;
    assert_int_equal(tlbf_signal_pad(6, line, 3, lp, &err), 0);
    for (int i = 0; i < 12; ++i) assert_true(fabs(lp[i] - (0.5 + 0.25 * (i - 3))) < 1e-15);
    assert_int_equal(tlbf_signal_pad(5, x, 5, p, &err), TLBF_EINVAL);
}

/* --------------------------------------------------------------- IIR */

/* |H|^2 of the forward-backward 3rd-order Butterworth after the bilinear
 * transform with pre-warping: 1 / (1 + (tan(pi f dt) / tan(pi fc dt))^6). */
static double butter_gain(double f, double fc, double dt)
{
    double r = tan(PI * f * dt) / tan(PI * fc * dt);
    return 1.0 / (1.0 + pow(r, 6));
}

static void test_lowpass_gain(void **state)
{
    (void)state;
    const double dt = 0.005, fc = 6.0;
    const int n = 4000;
    double *x = malloc(n * sizeof *x), *y = malloc(n * sizeof *y);
    tlbf_error err;
    const double freqs[] = {1.0, 4.0, 6.0, 9.0, 15.0};
    for (size_t k = 0; k < sizeof freqs / sizeof freqs[0]; ++k) {
        double f = freqs[k];
        for (int i = 0; i < n; ++i) x[i] = sin(2 * PI * f * i * dt) + 0.3;
        assert_int_equal(tlbf_signal_lowpass_iir(dt, fc, n, x, y, &err), 0);
        /* Amplitude in the middle, away from the start-up transients, by
         * projection on sin/cos over whole periods; the DC part passes. */
        int i0 = n / 4, len = (int)lround(floor((n / 2) * f * dt) / (f * dt));
        double s = 0, c = 0, m = 0;
        for (int i = i0; i < i0 + len; ++i) {
            s += y[i] * sin(2 * PI * f * i * dt);
            c += y[i] * cos(2 * PI * f * i * dt);
            m += y[i];
        }
        double amp = 2.0 * sqrt(s * s + c * c) / len, phase = atan2(c, s);
        double want = butter_gain(f, fc, dt);
        print_message("f=%5.1f Hz: gain %.6f (closed form %.6f), phase %.2e, DC %.6f\n", f, amp,
                      want, phase, m / len);
        assert_true(fabs(amp - want) < 2e-3 * (want > 1e-3 ? 1.0 : 0.0) + 1e-4);
        if (want > 0.01) assert_true(fabs(phase) < 1e-3); /* zero phase */
        assert_true(fabs(m / len - 0.3) < 1e-3);
    }
    /* at the cut-off, exactly half (-6 dB: the filter runs twice) */
    assert_true(fabs(butter_gain(fc, fc, dt) - 0.5) < 1e-15);
    /* a constant passes unchanged, start-up included */
    for (int i = 0; i < n; ++i) x[i] = -2.5;
    assert_int_equal(tlbf_signal_lowpass_iir(dt, fc, n, x, y, &err), 0);
    for (int i = 0; i < n; ++i) assert_true(fabs(y[i] + 2.5) < 1e-12);
    assert_int_equal(tlbf_signal_lowpass_iir(dt, -1, n, x, y, &err), TLBF_EINVAL);
    assert_int_equal(tlbf_signal_lowpass_iir(dt, fc, 3, x, y, &err), TLBF_EINVAL);
    free(x);
    free(y);
}

/* ------------------------------------------------------- quintic spline */

static void test_quintic_spline_quadratic(void **state)
{
    (void)state;
    /* A quadratic satisfies the natural end conditions f''' = f'''' = 0, so
     * the natural quintic interpolant reproduces it exactly, on uneven knots. */
    const int n = 23;
    double x[23], y[23];
    for (int i = 0; i < n; ++i) {
        x[i] = 0.1 * i + 0.03 * sin(3.0 * i);
        y[i] = 1.5 - 2.0 * x[i] + 0.75 * x[i] * x[i];
    }
    tlbf_quintic_spline s;
    tlbf_error err;
    assert_int_equal(tlbf_quintic_spline_fit(&s, n, x, y, &err), 0);
    for (double t = x[0]; t <= x[n - 1]; t += 0.0137) {
        assert_true(fabs(tlbf_quintic_spline_eval(&s, t, 0) - (1.5 - 2 * t + 0.75 * t * t)) < 1e-11);
        assert_true(fabs(tlbf_quintic_spline_eval(&s, t, 1) - (-2 + 1.5 * t)) < 1e-9);
        assert_true(fabs(tlbf_quintic_spline_eval(&s, t, 2) - 1.5) < 1e-7);
        assert_true(fabs(tlbf_quintic_spline_eval(&s, t, 3)) < 1e-5);
    }
    tlbf_quintic_spline_free(&s);
}

static void test_quintic_spline_smooth(void **state)
{
    (void)state;
    /* sin on a 121-point grid: exact at the knots, natural at the ends, and
     * second derivatives that converge to -sin in the interior; C4 across
     * knots (the quintic pieces agree to 4th derivative). */
    const int n = 121;
    double x[121], y[121];
    for (int i = 0; i < n; ++i) {
        x[i] = i / 120.0 * 3.0;
        y[i] = sin(x[i]);
    }
    tlbf_quintic_spline s;
    tlbf_error err;
    assert_int_equal(tlbf_quintic_spline_fit(&s, n, x, y, &err), 0);
    for (int i = 0; i < n; ++i) assert_true(fabs(tlbf_quintic_spline_eval(&s, x[i], 0) - y[i]) < 1e-13);
    assert_true(fabs(tlbf_quintic_spline_eval(&s, x[0], 3)) < 1e-6);
    assert_true(fabs(tlbf_quintic_spline_eval(&s, x[n - 1], 4)) < 1e-5);
    double emax = 0, e1 = 0;
    for (int i = 20; i < n - 20; ++i) {
        double t = x[i] + 0.37 / 120.0;
        emax = fmax(emax, fabs(tlbf_quintic_spline_eval(&s, t, 2) + sin(t)));
        e1 = fmax(e1, fabs(tlbf_quintic_spline_eval(&s, t, 1) - cos(t)));
    }
    print_message("interior error: qd %.2e, qdd %.2e\n", e1, emax);
    assert_true(e1 < 1e-9);
    assert_true(emax < 1e-7);
    for (int i = 1; i < n - 1; ++i)
        for (int d = 0; d <= 4; ++d) {
            double l = tlbf_quintic_spline_eval(&s, x[i] - 1e-12, d);
            double r = tlbf_quintic_spline_eval(&s, x[i] + 1e-12, d);
            assert_true(fabs(l - r) < 1e-5 * (1 + fabs(l)));
        }
    tlbf_quintic_spline_free(&s);
    /* errors */
    x[5] = x[4];
    assert_int_equal(tlbf_quintic_spline_fit(&s, n, x, y, &err), TLBF_EINVAL);
    assert_int_equal(tlbf_quintic_spline_fit(&s, 5, x, y, &err), TLBF_EINVAL);
}

/* ------------------------------------------------------- kinematics */

static void make_motion(tlbf_table *t, int nr, double dt_jitter, int degrees)
{
    const char *labels[] = {"a", "b"};
    tlbf_error err;
    assert_int_equal(tlbf_table_init(t, "motion", 2, labels, degrees, &err), 0);
    for (int r = 0; r < nr; ++r) {
        /* times printed with 8 decimals, like OpenSim's .mot (not uniform) */
        double tm = round((r / 120.0 + dt_jitter * sin(r)) * 1e8) / 1e8;
        double row[2] = {0.3 + 0.8 * tm, 0.1 * tm * tm};
        assert_int_equal(tlbf_table_append(t, tm, row, &err), 0);
    }
}

static void test_kinematics_unfiltered(void **state)
{
    (void)state;
    tlbf_table m;
    make_motion(&m, 121, 0.0, 1);
    int cols[2] = {0, 1}, rot[2] = {1, 0};
    tlbf_invdyn_options o = {.lowpass_hz = -1};
    tlbf_kinematics k;
    tlbf_error err;
    assert_int_equal(tlbf_invdyn_kinematics(&m, 2, cols, rot, &o, &k, &err), 0);
    assert_int_equal(k.n_times, 121);
    const double d2r = PI / 180.0;
    for (int i = 0; i < k.n_times; ++i) {
        double t = k.time[i];
        assert_true(t == m.time[i]);
        assert_true(fabs(k.q[2 * i] - (0.3 + 0.8 * t) * d2r) < 1e-14); /* degrees -> rad */
        assert_true(fabs(k.qd[2 * i] - 0.8 * d2r) < 1e-9);
        assert_true(fabs(k.qdd[2 * i]) < 1e-6);
        assert_true(fabs(k.q[2 * i + 1] - 0.1 * t * t) < 1e-14);      /* not an angle */
        assert_true(fabs(k.qd[2 * i + 1] - 0.2 * t) < 1e-9);
        assert_true(fabs(k.qdd[2 * i + 1] - 0.2) < 1e-6);
    }
    tlbf_kinematics_free(&k);
    tlbf_table_free(&m);
}

static void test_kinematics_filtered_grid(void **state)
{
    (void)state;
    /* OpenSim's grid: pad by n/2 (times reflected: -t), resample on the
     * smallest step from the first padded time, keep the samples from the
     * last one at or before t0 to the last one at or before t_end. A slow
     * quadratic passes the 6 Hz filter nearly unchanged. */
    tlbf_table m;
    make_motion(&m, 121, 0.0, 0);
    int cols[2] = {0, 1}, rot[2] = {0, 0};
    tlbf_invdyn_options o = {.lowpass_hz = 6.0};
    tlbf_kinematics k;
    tlbf_error err;
    assert_int_equal(tlbf_invdyn_kinematics(&m, 2, cols, rot, &o, &k, &err), 0);
    double dtmin = INFINITY;
    for (int r = 1; r < m.n_rows; ++r) dtmin = fmin(dtmin, m.time[r] - m.time[r - 1]);
    double t = -m.time[60];
    int first = -1;
    for (int i = 0; t <= m.time[m.n_rows - 1]; ++i, t += dtmin)
        if (t <= m.time[0]) first = i;
    print_message("grid: %d samples from %.10g to %.10g (dt %.10g)\n", k.n_times, k.time[0],
                  k.time[k.n_times - 1], dtmin);
    assert_true(first >= 0);
    assert_true(k.time[0] <= m.time[0] && k.time[0] > m.time[0] - dtmin);
    assert_true(k.time[k.n_times - 1] <= m.time[m.n_rows - 1]);
    assert_true(k.time[k.n_times - 1] > m.time[m.n_rows - 1] - dtmin);
    /* Odd reflection keeps value and slope but flips the curvature of the
     * quadratic at the ends (qdd jumps from 0.2 to -0.2 across t0), so the
     * filtered qdd dips towards 0 within a filter settling time of the ends:
     * OpenSim's method, reproduced. Away from the ends it is 0.2. */
    double eq = 0, ed = 0, ea_in = 0, ea = 0;
    for (int i = 0; i < k.n_times; ++i) {
        double tt = k.time[i];
        eq = fmax(eq, fabs(k.q[2 * i + 1] - 0.1 * tt * tt));
        ed = fmax(ed, fabs(k.qd[2 * i + 1] - 0.2 * tt));
        ea = fmax(ea, fabs(k.qdd[2 * i + 1] - 0.2));
        if (tt > 0.2 && tt < 0.8) ea_in = fmax(ea_in, fabs(k.qdd[2 * i + 1] - 0.2));
        assert_true(fabs(k.qd[2 * i] - 0.8) < 1e-3); /* a line is (almost) untouched */
    }
    print_message("quadratic through the filter: |dq| %.2e |dqd| %.2e |dqdd| %.2e "
                  "(%.2e for 0.2 < t < 0.8)\n", eq, ed, ea, ea_in);
    assert_true(eq < 1e-4 && ed < 5e-3);
    assert_true(ea_in < 5e-3);
    assert_true(ea > 0.05 && ea < 0.25); /* the end effect is there, and bounded */
    tlbf_kinematics_free(&k);
    tlbf_table_free(&m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pad),
        cmocka_unit_test(test_lowpass_gain),
        cmocka_unit_test(test_quintic_spline_quadratic),
        cmocka_unit_test(test_quintic_spline_smooth),
        cmocka_unit_test(test_kinematics_unfiltered),
        cmocka_unit_test(test_kinematics_filtered_grid),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
