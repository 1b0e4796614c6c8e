/* test_invdyn.c - inverse dynamics over a motion: the signal-processing
 * pieces against closed forms (Butterworth magnitude response, polynomial
 * reproduction of the natural quintic spline, odd reflection), and the
 * whole tool on arm26 against OpenSim's own InverseDynamicsTool results,
 * filtered and unfiltered, plus the bad-input paths. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"
#include "tlbf_dynamics.h"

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
    for (int i = 0; i < 11; ++i)
        assert_true(p[i] == want[i]);
    /* A straight line stays a straight line. */
    double line[6], lp[12];
    for (int i = 0; i < 6; ++i)
        line[i] = 0.5 + 0.25 * i;
    assert_int_equal(tlbf_signal_pad(6, line, 3, lp, &err), 0);
    for (int i = 0; i < 12; ++i)
        assert_near(lp[i], (0.5 + 0.25 * (i - 3)), 1e-15);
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
        for (int i = 0; i < n; ++i)
            x[i] = sin(2 * PI * f * i * dt) + 0.3;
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
        assert_near(amp, want, 2e-3 * (want > 1e-3 ? 1.0 : 0.0) + 1e-4);
        if (want > 0.01) assert_near(phase, 0.0, 1e-3); /* zero phase */
        assert_near(m / len, 0.3, 1e-3);
    }
    /* at the cut-off, exactly half (-6 dB: the filter runs twice) */
    assert_near(butter_gain(fc, fc, dt), 0.5, 1e-15);
    /* a constant passes unchanged, start-up included */
    for (int i = 0; i < n; ++i)
        x[i] = -2.5;
    assert_int_equal(tlbf_signal_lowpass_iir(dt, fc, n, x, y, &err), 0);
    for (int i = 0; i < n; ++i)
        assert_near(y[i], -2.5, 1e-12);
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
        assert_near(tlbf_quintic_spline_eval(&s, t, 0), (1.5 - 2 * t + 0.75 * t * t), 1e-11);
        assert_near(tlbf_quintic_spline_eval(&s, t, 1), (-2 + 1.5 * t), 1e-9);
        assert_near(tlbf_quintic_spline_eval(&s, t, 2), 1.5, 1e-7);
        assert_near(tlbf_quintic_spline_eval(&s, t, 3), 0.0, 1e-5);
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
    for (int i = 0; i < n; ++i)
        assert_near(tlbf_quintic_spline_eval(&s, x[i], 0), y[i], 1e-13);
    assert_near(tlbf_quintic_spline_eval(&s, x[0], 3), 0.0, 1e-6);
    assert_near(tlbf_quintic_spline_eval(&s, x[n - 1], 4), 0.0, 1e-5);
    double emax = 0, e1 = 0;
    for (int i = 20; i < n - 20; ++i) {
        double t = x[i] + 0.37 / 120.0;
        emax = fmax(emax, fabs(tlbf_quintic_spline_eval(&s, t, 2) + sin(t)));
        e1 = fmax(e1, fabs(tlbf_quintic_spline_eval(&s, t, 1) - cos(t)));
    }
    print_message("interior error: qd %.2e, qdd %.2e\n", e1, emax);
    assert_below(e1, 1e-9);
    assert_below(emax, 1e-7);
    for (int i = 1; i < n - 1; ++i)
        for (int d = 0; d <= 4; ++d) {
            double l = tlbf_quintic_spline_eval(&s, x[i] - 1e-12, d);
            double r = tlbf_quintic_spline_eval(&s, x[i] + 1e-12, d);
            assert_near(l, r, 1e-5 * (1 + fabs(l)));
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
        assert_near(k.q[2 * i], (0.3 + 0.8 * t) * d2r, 1e-14); /* degrees -> rad */
        assert_near(k.qd[2 * i], 0.8 * d2r, 1e-9);
        assert_near(k.qdd[2 * i], 0.0, 1e-6);
        assert_near(k.q[2 * i + 1], 0.1 * t * t, 1e-14); /* not an angle */
        assert_near(k.qd[2 * i + 1], 0.2 * t, 1e-9);
        assert_near(k.qdd[2 * i + 1], 0.2, 1e-6);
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
    for (int r = 1; r < m.n_rows; ++r)
        dtmin = fmin(dtmin, m.time[r] - m.time[r - 1]);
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
        assert_near(k.qd[2 * i], 0.8, 1e-3); /* a line is (almost) untouched */
    }
    print_message("quadratic through the filter: |dq| %.2e |dqd| %.2e |dqdd| %.2e "
                  "(%.2e for 0.2 < t < 0.8)\n",
                  eq, ed, ea, ea_in);
    assert_true(eq < 1e-4 && ed < 5e-3);
    assert_below(ea_in, 5e-3);
    assert_true(ea > 0.05 && ea < 0.25); /* the end effect is there, and bounded */
    tlbf_kinematics_free(&k);
    tlbf_table_free(&m);
}

/* ------------------------------------------- arm26 against OpenSim */

#define ARM26_REF "arm26/reference_results_opensim-models/"

typedef struct compare_stats {
    double rms[2], max[2], peak[2];
    int n;
} compare_stats;

/* Per-coordinate RMS and maximum of (ours - OpenSim) over OpenSim's rows,
 * matched by time (the grids coincide to the 8 printed decimals). */
static void compare_to_reference(const tlbf_table *ours, const char *ref_path, compare_stats *cs)
{
    tlbf_table ref;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(ref_path, &ref, &err), 0);
    assert_int_equal(ref.n_cols, 2);
    assert_int_equal(ours->n_cols, 2);
    assert_int_equal(ours->n_rows, ref.n_rows);
    memset(cs, 0, sizeof *cs);
    for (int c = 0; c < 2; ++c) {
        int oc = tlbf_table_find(ours, ref.labels[c]);
        assert_true(oc >= 0); /* OpenSim's column names */
        double ss = 0;
        for (int r = 0; r < ref.n_rows; ++r) {
            assert_near(ours->time[r], ref.time[r], 1e-8);
            double dlt = ours->data[r * 2 + oc] - ref.data[r * 2 + c];
            ss += dlt * dlt;
            cs->max[c] = fmax(cs->max[c], fabs(dlt));
            cs->peak[c] = fmax(cs->peak[c], fabs(ref.data[r * 2 + c]));
        }
        cs->rms[c] = sqrt(ss / ref.n_rows);
        print_message("  %-24s RMS %.3e N m (%.3f%% of peak %.3f), max %.3e (%.3f%%)\n",
                      ref.labels[c], cs->rms[c], 100 * cs->rms[c] / cs->peak[c], cs->peak[c],
                      cs->max[c], 100 * cs->max[c] / cs->peak[c]);
    }
    cs->n = ref.n_rows;
    tlbf_table_free(&ref);
}

static int arm26_invdyn(const char *model, const char *motion, double lowpass, tlbf_table *out,
                        tlbf_notes *notes)
{
    tlbf_model_desc d;
    tlbf_system *sys = NULL;
    tlbf_table m;
    tlbf_error err;
    tlbf_notes rn = {0, NULL};
    tlbf_osim_options oo = {0};
    int rc = tlbf_model_read_osim(model, &oo, &d, &rn, &err);
    tlbf_notes_free(&rn);
    if (rc) {
        print_error("%s\n", err.message);
        return rc;
    }
    rc = tlbf_system_build(&d, &sys, &err);
    if (!rc) rc = tlbf_table_read(motion, &m, &err);
    if (!rc) {
        tlbf_invdyn_options o = {.lowpass_hz = lowpass};
        rc = tlbf_invdyn_run(sys, &m, &o, out, notes, &err);
        tlbf_table_free(&m);
    }
    if (rc) print_message("error: %s\n", err.message);
    if (sys) tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
    return rc;
}

/* OpenSim prints 8 decimals: a faithful reproduction differs by at most
 * 5e-9 N m per value. The pipeline reaches that (docs/validation.md), so the
 * bounds are the rounding of the reference file (with a 2x margin), far
 * below the 1% of peak the issue asks for. */
#define ARM26_MAX_ABS 1e-8   /* N m */
#define ARM26_RMS_BOUND 1e-8 /* of the coordinate's peak moment */

static void test_arm26_filtered(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(model, "arm26/arm26.osim");
    TLBF_REQUIRE_DATA(ik, ARM26_REF "InverseKinematics/arm26_InverseKinematics.mot");
    TLBF_REQUIRE_DATA(ref, ARM26_REF "InverseDynamics/FilteredResults/arm26_InverseDynamics.sto");
    tlbf_table out;
    tlbf_notes notes = {0, NULL};
    assert_int_equal(arm26_invdyn(model, ik, 6.0, &out, &notes), 0);
    print_message("arm26, --lowpass 6 vs OpenSim FilteredResults:\n");
    compare_stats cs;
    compare_to_reference(&out, ref, &cs);
    for (int c = 0; c < 2; ++c) {
        assert_below(cs.rms[c] / cs.peak[c], ARM26_RMS_BOUND);
        assert_below(cs.max[c], ARM26_MAX_ABS);
    }
    tlbf_notes_free(&notes);
    tlbf_table_free(&out);
}

static void test_arm26_unfiltered(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(model, "arm26/arm26.osim");
    TLBF_REQUIRE_DATA(ik, ARM26_REF "InverseKinematics/arm26_InverseKinematics.mot");
    TLBF_REQUIRE_DATA(ref, ARM26_REF "InverseDynamics/UnfilteredResults/arm26_InverseDynamics.sto");
    tlbf_table out;
    tlbf_notes notes = {0, NULL};
    assert_int_equal(arm26_invdyn(model, ik, -1.0, &out, &notes), 0);
    print_message("arm26, unfiltered vs OpenSim UnfilteredResults:\n");
    compare_stats cs;
    compare_to_reference(&out, ref, &cs);
    for (int c = 0; c < 2; ++c) {
        assert_below(cs.rms[c] / cs.peak[c], ARM26_RMS_BOUND);
        assert_below(cs.max[c], ARM26_MAX_ABS);
    }
    tlbf_notes_free(&notes);
    tlbf_table_free(&out);
}

/* ------------------------------------------------------- bad input */

static const char *tmp_file(const char *name, const char *text)
{
    static char path[4][4096];
    static int k;
    char *p = path[k++ % 4];
    snprintf(p, 4096, "%s/%s", tlbf_test_tmpdir(), name);
    FILE *f = fopen(p, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    return p;
}

/* A 2-column arm26 motion in degrees with `rows` rows and extra text. */
static const char *arm26_motion(const char *name, const char *labels, int rows, int bad_row,
                                const char *bad_value)
{
    static char text[65536];
    int n = snprintf(text, sizeof text,
                     "Coordinates\nversion=1\nnRows=%d\nnColumns=3\ninDegrees=yes\nendheader\n%s\n",
                     rows, labels);
    for (int r = 0; r < rows; ++r) {
        double t = r * 0.01;
        if (r == bad_row && !bad_value) t = (r - 2) * 0.01; /* goes back in time */
        char v[64];
        snprintf(v, sizeof v, "%.6f", 30.0 * sin(t));
        n += snprintf(text + n, sizeof text - (size_t)n, "%.8f\t%s\t%.6f\n", t,
                      r == bad_row && bad_value ? bad_value : v, 45.0 + 20.0 * t);
    }
    return tmp_file(name, text);
}

static void test_bad_input(void **state)
{
    (void)state;
    /* the hand-written planar arm of tests/data, so this runs without the
     * reference data */
    tlbf_model_desc d;
    tlbf_system *sys = NULL;
    tlbf_error err;
    assert_int_equal(
        tlbf_model_read_json(tlbf_test_source("tests/data/models/arm2.json"), NULL, &d, &err), 0);
    assert_int_equal(tlbf_system_build(&d, &sys, &err), 0);
    tlbf_invdyn_options o = {.lowpass_hz = 6.0, .source = "test.mot"};
    tlbf_table m, out;
    tlbf_notes notes = {0, NULL};

    /* a model coordinate missing from the motion: named */
    const char *p =
        arm26_motion("missing.mot", "time\tshoulder_flexion\tsomething_else", 40, -1, NULL);
    assert_int_equal(tlbf_table_read(p, &m, &err), 0);
    assert_int_equal(tlbf_invdyn_run(sys, &m, &o, &out, &notes, &err), TLBF_EINVAL);
    print_message("%s\n", err.message);
    assert_non_null(strstr(
        err.message, "motion lacks 1 of the model's 2 unlocked coordinates: 'elbow_flexion'"));
    tlbf_table_free(&m);

    /* an extra column: a note, and the result is the same as without it */
    p = arm26_motion("extra.mot", "time\tshoulder_flexion\telbow_flexion", 40, -1, NULL);
    tlbf_table base;
    assert_int_equal(tlbf_table_read(p, &m, &err), 0);
    assert_int_equal(tlbf_invdyn_run(sys, &m, &o, &base, &notes, &err), 0);
    assert_int_equal(notes.count, 0);
    tlbf_table_free(&m);
    {
        char text[65536];
        int n = snprintf(text, sizeof text,
                         "x\nversion=1\ninDegrees=yes\nendheader\n"
                         "time\telbow_flexion\tpelvis_tilt\tshoulder_flexion\n");
        for (int r = 0; r < 40; ++r) {
            double t = r * 0.01;
            n += snprintf(text + n, sizeof text - (size_t)n, "%.8f\t%.6f\t7\t%.6f\n", t,
                          45.0 + 20.0 * t, 30.0 * sin(t));
        }
        p = tmp_file("extra2.mot", text);
    }
    assert_int_equal(tlbf_table_read(p, &m, &err), 0);
    assert_int_equal(tlbf_invdyn_run(sys, &m, &o, &out, &notes, &err), 0);
    assert_int_equal(notes.count, 1);
    print_message("note: %s\n", notes.lines[0]);
    assert_non_null(strstr(notes.lines[0],
                           "test.mot: 1 column is not a model coordinate, ignored: 'pelvis_tilt'"));
    assert_int_equal(out.n_rows, base.n_rows);
    assert_memory_equal(out.data, base.data, (size_t)out.n_rows * 2 * sizeof(double));
    tlbf_table_free(&out);
    tlbf_table_free(&base);
    tlbf_table_free(&m);
    tlbf_notes_free(&notes);

    /* non-monotonic time and bad numbers: the reader names file and line */
    p = arm26_motion("back.mot", "time\tshoulder_flexion\telbow_flexion", 40, 17, NULL);
    assert_int_equal(tlbf_table_read(p, &m, &err), TLBF_EPARSE);
    print_message("%s\n", err.message);
    assert_non_null(
        strstr(err.message, "back.mot:25: time 0.15 is not after the previous row's 0.16"));
    p = arm26_motion("nan.mot", "time\tshoulder_flexion\telbow_flexion", 40, 3, "1.2.3");
    assert_int_equal(tlbf_table_read(p, &m, &err), TLBF_EPARSE);
    assert_non_null(
        strstr(err.message, "nan.mot:11: column 'shoulder_flexion': bad number '1.2.3'"));

    /* too short to differentiate */
    p = arm26_motion("short.mot", "time\tshoulder_flexion\telbow_flexion", 4, -1, NULL);
    assert_int_equal(tlbf_table_read(p, &m, &err), 0);
    assert_int_equal(tlbf_invdyn_run(sys, &m, &o, &out, NULL, &err), TLBF_EINVAL);
    assert_non_null(strstr(err.message, "4 rows"));
    tlbf_table_free(&m);
    tlbf_system_free(sys);

    /* a locked coordinate the motion moves */
    int e = tlbf_model_find_coordinate(&d, "elbow_flexion");
    assert_true(e >= 0);
    d.coords[e].locked = 1;
    d.coords[e].default_value = 0.5;
    assert_int_equal(tlbf_system_build(&d, &sys, &err), 0);
    assert_int_equal(tlbf_system_n(sys), 1);
    p = arm26_motion("locked.mot", "time\tshoulder_flexion\telbow_flexion", 40, -1, NULL);
    assert_int_equal(tlbf_table_read(p, &m, &err), 0);
    assert_int_equal(tlbf_invdyn_run(sys, &m, &o, &out, NULL, &err), TLBF_EINVAL);
    print_message("%s\n", err.message);
    assert_non_null(strstr(err.message, "coordinate 'elbow_flexion' is locked at 0.5"));
    tlbf_table_free(&m);
    tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
}

/* ------------------------------------- the constrained shoulder (n 13) */

/* A motion in degrees whose coordinates are quadratics of time, consistent
 * with eq. (37): the quintic spline reproduces quadratics, so the tool's
 * tau must equal tlbf_inverse_dynamics at the analytic q, qdot, qddot. */
static void test_shoulder_quadratic_motion(void **state)
{
    (void)state;
    tlbf_model_desc d;
    tlbf_system *sys = NULL;
    tlbf_error err;
    assert_int_equal(tlbf_model_read_json(tlbf_test_source("models/shoulder_desapio13.json"),
                                          "constrained", &d, &err),
                     0);
    assert_int_equal(tlbf_system_build(&d, &sys, &err), 0);
    const int n = tlbf_system_n(sys);
    assert_int_equal(n, 13);
    const char *labels[13];
    for (int i = 0; i < n; ++i)
        labels[i] = tlbf_system_coordinate_name(sys, i);
    const double slopes[5] = {-0.242001, 0.1025, 0.178, -0.049, 0.396002};
    double a[13], b[13], c[13];
    for (int i = 0; i < n; ++i) {
        a[i] = 0.2 * sin(i + 1.0);
        b[i] = 0.5 * cos(2.0 * i);
        c[i] = 0.8 * sin(3.0 * i + 0.5);
    }
    a[6] = 1.0; /* shoulder_elv */
    for (int i = 0; i < 5; ++i) {
        a[i] = slopes[i] * a[6];
        b[i] = slopes[i] * b[6];
        c[i] = slopes[i] * c[6];
    }
    a[7] = -a[5];
    b[7] = -b[5];
    c[7] = -c[5];
    tlbf_table m;
    assert_int_equal(tlbf_table_init(&m, "quadratic", n, labels, 1, &err), 0);
    const double r2d = 180.0 / PI;
    for (int r = 0; r < 101; ++r) {
        double t = 0.01 * r, row[13];
        for (int i = 0; i < n; ++i)
            row[i] = (a[i] + b[i] * t + c[i] * t * t) * r2d;
        assert_int_equal(tlbf_table_append(&m, t, row, &err), 0);
    }
    tlbf_invdyn_options o = {.lowpass_hz = -1, .source = "quadratic.mot"};
    tlbf_table out;
    assert_int_equal(tlbf_invdyn_run(sys, &m, &o, &out, NULL, &err), 0);
    assert_int_equal(out.n_rows, 101);
    assert_string_equal(out.labels[6], "shoulder_elv_moment");
    tlbf_state *st;
    assert_int_equal(tlbf_state_create(sys, &st, &err), 0);
    double worst = 0, scale = 0;
    for (int r = 0; r < 101; ++r) {
        double t = out.time[r], q[13], u[13], ud[13], tau[13];
        for (int i = 0; i < n; ++i) {
            q[i] = a[i] + b[i] * t + c[i] * t * t;
            u[i] = b[i] + 2 * c[i] * t;
            ud[i] = 2 * c[i];
        }
        assert_int_equal(tlbf_state_set_q(sys, st, q, &err), 0);
        assert_int_equal(tlbf_state_set_u(sys, st, u, &err), 0);
        assert_int_equal(tlbf_inverse_dynamics(sys, st, ud, tau, &err), 0);
        for (int i = 0; i < n; ++i) {
            worst = fmax(worst, fabs(out.data[r * n + i] - tau[i]));
            scale = fmax(scale, fabs(tau[i]));
        }
    }
    print_message("shoulder, quadratic motion: max |tau - tau_exact| %.2e N m (peak %.3f N m)\n",
                  worst, scale);
    assert_below(worst, 1e-6 * scale);
    tlbf_state_free(st);
    tlbf_table_free(&out);
    tlbf_table_free(&m);
    tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
}

/* A motion that no force drives (arm26 falling under gravity, simulated by
 * `tlbf simulate`, written by the streaming writer with OpenSim 4 state
 * labels) must give zero generalized forces: an end-to-end check of the
 * reader, the label matching and the differentiation against the
 * integrator. The spline's natural end conditions (third and fourth
 * derivatives 0) do not hold for the true motion, so the first and last few
 * samples are worse, as in OpenSim. */
static void test_free_fall_gives_zero_forces(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(model, "arm26/arm26.osim");
    char cmd[16384], states[2048], id[2048];
    snprintf(states, sizeof states, "%s/fall.sto", tlbf_test_tmpdir());
    snprintf(id, sizeof id, "%s/fall_id.sto", tlbf_test_tmpdir());
    snprintf(cmd, sizeof cmd, "'%s' simulate '%s' --out '%s' --duration 1 --interval 0.005",
             tlbf_test_exe(), model, states);
    assert_int_equal(tlbf_test_run(cmd, NULL), 0);
    snprintf(cmd, sizeof cmd, "'%s' invdyn '%s' '%s' --out '%s'", tlbf_test_exe(), model, states,
             id);
    char *output = NULL;
    assert_int_equal(tlbf_test_run(cmd, &output), 0);
    assert_non_null(strstr(output, "2 columns are not model coordinates")); /* the speeds */
    free(output);
    tlbf_table t;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(id, &t, &err), 0);
    assert_int_equal(t.n_rows, 201);
    double interior = 0, ends = 0;
    for (int r = 0; r < t.n_rows; ++r)
        for (int c = 0; c < 2; ++c) {
            double v = fabs(t.data[r * 2 + c]);
            if (r >= 10 && r < t.n_rows - 10)
                interior = fmax(interior, v);
            else
                ends = fmax(ends, v);
        }
    print_message("free fall: max |tau| %.2e N m inside, %.2e N m in the first/last 10 samples "
                  "(gravity torques are ~1 N m)\n",
                  interior, ends);
    assert_below(interior, 1e-6);
    assert_below(ends, 5e-3);
    tlbf_table_free(&t);
}

/* ---------------------------------------------------------- the CLI */

static void test_cli(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(model, "arm26/arm26.osim");
    TLBF_REQUIRE_DATA(ik, ARM26_REF "InverseKinematics/arm26_InverseKinematics.mot");
    TLBF_REQUIRE_DATA(ref, ARM26_REF "InverseDynamics/FilteredResults/arm26_InverseDynamics.sto");
    char cmd[8192], out_path[4096];
    char *output = NULL;
    snprintf(out_path, sizeof out_path, "%s/cli_id.sto", tlbf_test_tmpdir());
    snprintf(cmd, sizeof cmd, "'%s' invdyn '%s' '%s' --lowpass 6 --out '%s'", tlbf_test_exe(),
             model, ik, out_path);
    int rc = tlbf_test_run(cmd, &output);
    print_message("%s", output ? output : "");
    assert_int_equal(rc, 0);
    free(output);
    tlbf_table out;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(out_path, &out, &err), 0);
    assert_string_equal(out.name, "Inverse Dynamics Generalized Forces");
    assert_int_equal(out.in_degrees, 0);
    compare_stats cs;
    compare_to_reference(&out, ref, &cs);
    for (int c = 0; c < 2; ++c)
        assert_below(cs.max[c], ARM26_MAX_ABS);
    tlbf_table_free(&out);

    /* a motion lacking a coordinate: exit 1 and a message naming it */
    const char *bad = arm26_motion("cli_missing.mot", "time\tr_shoulder_elev\tfoo", 40, -1, NULL);
    snprintf(cmd, sizeof cmd, "'%s' invdyn '%s' '%s' --out '%s'", tlbf_test_exe(), model, bad,
             out_path);
    rc = tlbf_test_run(cmd, &output);
    print_message("%s", output ? output : "");
    assert_int_equal(rc, 1);
    assert_non_null(output);
    assert_non_null(strstr(output, "tlbf: error: "));
    assert_non_null(strstr(output,
                           "cli_missing.mot: the motion lacks 1 of the model's 2 unlocked "
                           "coordinates: 'r_elbow_flex'"));
    free(output);
    /* usage errors */
    snprintf(cmd, sizeof cmd, "'%s' invdyn '%s' '%s' --lowpass -3 --out x.sto", tlbf_test_exe(),
             model, ik);
    assert_int_equal(tlbf_test_run(cmd, NULL), 2);
    snprintf(cmd, sizeof cmd, "'%s' invdyn '%s' '%s'", tlbf_test_exe(), model, ik);
    assert_int_equal(tlbf_test_run(cmd, NULL), 2);
}

/* A SIMM-era copy of the arm26 IK motion (no version= and no inDegrees
 * lines) is read in degrees, as OpenSim's Storage reads it, with a note
 * saying so: the moments equal those from the original file bit for bit. */
static void test_cli_legacy_motion_in_degrees(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(model, "arm26/arm26.osim");
    TLBF_REQUIRE_DATA(ik, ARM26_REF "InverseKinematics/arm26_InverseKinematics.mot");
    FILE *in = fopen(ik, "r");
    assert_non_null(in);
    char legacy[4096], line[4096];
    snprintf(legacy, sizeof legacy, "%s/legacy_ik.mot", tlbf_test_tmpdir());
    FILE *out = fopen(legacy, "w");
    assert_non_null(out);
    int dropped = 0;
    while (fgets(line, sizeof line, in)) {
        if (!strncmp(line, "version=", 8) || !strncmp(line, "inDegrees=", 10)) {
            ++dropped;
            continue;
        }
        fputs(line, out);
    }
    fclose(in);
    fclose(out);
    assert_int_equal(dropped, 2);

    char cmd[16384], path_new[4096], path_old[4096];
    snprintf(path_new, sizeof path_new, "%s/legacy_id.sto", tlbf_test_tmpdir());
    snprintf(path_old, sizeof path_old, "%s/versioned_id.sto", tlbf_test_tmpdir());
    char *output = NULL;
    snprintf(cmd, sizeof cmd, "'%s' invdyn '%s' '%s' --lowpass 6 --out '%s'", tlbf_test_exe(),
             model, legacy, path_new);
    assert_int_equal(tlbf_test_run(cmd, &output), 0);
    print_message("%s", output ? output : "");
    assert_non_null(output);
    assert_non_null(strstr(output, "legacy_ik.mot: angles read as degrees: the header has no "
                                   "version= line, so this is a SIMM-era motion file"));
    free(output);
    snprintf(cmd, sizeof cmd, "'%s' invdyn '%s' '%s' --lowpass 6 --out '%s'", tlbf_test_exe(),
             model, ik, path_old);
    assert_int_equal(tlbf_test_run(cmd, NULL), 0);

    tlbf_table a, b;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(path_new, &a, &err), 0);
    assert_int_equal(tlbf_table_read(path_old, &b, &err), 0);
    assert_int_equal(a.n_rows, b.n_rows);
    assert_int_equal(a.n_cols, b.n_cols);
    assert_memory_equal(a.data, b.data, (size_t)a.n_rows * (size_t)a.n_cols * sizeof(double));
    tlbf_table_free(&a);
    tlbf_table_free(&b);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pad),
        cmocka_unit_test(test_lowpass_gain),
        cmocka_unit_test(test_quintic_spline_quadratic),
        cmocka_unit_test(test_quintic_spline_smooth),
        cmocka_unit_test(test_kinematics_unfiltered),
        cmocka_unit_test(test_kinematics_filtered_grid),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_shoulder_quadratic_motion),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_arm26_filtered),
        cmocka_unit_test(test_arm26_unfiltered),
        cmocka_unit_test(test_cli),
        cmocka_unit_test(test_cli_legacy_motion_in_degrees),
        cmocka_unit_test(test_free_fall_gives_zero_forces),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, NULL, NULL);
}
