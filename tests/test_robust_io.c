/* test_robust_io.c - motions that used to give silent wrong answers or
 * misleading messages, the linear cost of inverse dynamics (counted, not
 * timed), and the worked example of every subcommand's --help. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <gsl/gsl_bspline.h>
#include <gsl/gsl_linalg.h>

#include "tlbf_test_util.h"

#include "tlbf_dynamics.h"
#include "tlbf_io.h"
#include "tlbf_model.h"

static const double PI = 3.14159265358979323846;

static const char *tmp_path(const char *name)
{
    static char buf[8][4096];
    static int next = 0;
    char *p = buf[next++ % 8];
    snprintf(p, 4096, "%s/%s", tlbf_test_tmpdir(), name);
    return p;
}

static const char *write_file(const char *name, const char *text)
{
    const char *p = tmp_path(name);
    FILE *f = fopen(p, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    return p;
}

/* A table of one angle column (degrees) at `rate` Hz with times rounded to
 * 8 decimals as OpenSim prints them, so the filter path resamples. */
static void sine_motion(tlbf_table *m, int rows, double rate)
{
    const char *labels[] = {"q"};
    tlbf_error err;
    assert_int_equal(tlbf_table_init(m, "sine", 1, labels, 1, &err), 0);
    for (int r = 0; r < rows; ++r) {
        double t = round(r / rate * 1e8) / 1e8;
        double v = 30.0 * sin(2 * PI * 0.5 * t);
        assert_int_equal(tlbf_table_append(m, t, &v, &err), 0);
    }
}

/* ------------------------------------------------ linear cost, counted */

/* The spline fit does a fixed amount of work per point: 2n + 3 B-spline
 * evaluations (n + 4 collocation rows, n - 1 Taylor expansions), whatever n.
 * GSL 2.7's evaluation, used before, scanned all n knots per point. */
static void test_spline_work_is_linear(void **state)
{
    (void)state;
    static const int sizes[] = {10, 1000, 100000};
    for (size_t k = 0; k < sizeof sizes / sizeof sizes[0]; ++k) {
        const int n = sizes[k];
        double *x = malloc((size_t)n * sizeof *x), *y = malloc((size_t)n * sizeof *y);
        assert_non_null(x);
        assert_non_null(y);
        for (int i = 0; i < n; ++i) {
            x[i] = i * 0.01 + 0.003 * sin(i); /* uneven knots */
            y[i] = sin(x[i]);
        }
        tlbf_quintic_spline s;
        tlbf_error err;
        assert_int_equal(tlbf_quintic_spline_fit(&s, n, x, y, &err), 0);
        assert_int_equal(s.work, 2L * n + 3);
        /* and it still interpolates, at the far end too */
        for (int i = n - 3; i < n; ++i)
            assert_near(tlbf_quintic_spline_eval(&s, x[i], 0), y[i], 1e-12);
        if (n > 100) /* interior accuracy: f'' = -sin, closed form */
            assert_near(tlbf_quintic_spline_eval(&s, x[n / 2] + 0.004, 2), -sin(x[n / 2] + 0.004),
                        1e-6);
        tlbf_quintic_spline_free(&s);
        free(x);
        free(y);
    }
}

/* The hand-written B-spline basis against GSL's (the one used before, whose
 * only fault was its linear interval search): the same natural quintic,
 * built here with gsl_bspline and a dense LU solve on 15 uneven knots, must
 * give the same values and derivatives 0..5 everywhere. */
static void test_spline_matches_gsl_bspline(void **state)
{
    (void)state;
    enum { N = 15, K = 6, NB = N + 4 };
    double x[N], y[N];
    for (int i = 0; i < N; ++i) {
        x[i] = i + 0.37 * sin(3.0 * i);
        y[i] = cos(0.7 * x[i]) + 0.1 * x[i] * x[i];
    }
    gsl_bspline_workspace *bw = gsl_bspline_alloc(K, N);
    gsl_vector *brk = gsl_vector_alloc(N), *rhs = gsl_vector_calloc(NB), *c = gsl_vector_alloc(NB);
    gsl_matrix *A = gsl_matrix_calloc(NB, NB), *dB = gsl_matrix_alloc(K, K);
    gsl_permutation *perm = gsl_permutation_alloc(NB);
    for (int i = 0; i < N; ++i)
        gsl_vector_set(brk, (size_t)i, x[i]);
    assert_int_equal(gsl_bspline_knots(brk, bw), 0);
    for (int r = 0; r < NB; ++r) { /* third and fourth derivatives 0 at both ends, f(x_i) = y_i */
        double at = r < 2 ? x[0] : r < N + 2 ? x[r - 2] : x[N - 1];
        size_t order = r < 2 ? (size_t)(3 + r) : r < N + 2 ? 0 : (size_t)(3 + r - N - 2), i0, i1;
        assert_int_equal(gsl_bspline_deriv_eval_nonzero(at, order, dB, &i0, &i1, bw), 0);
        for (size_t j = i0; j <= i1; ++j)
            gsl_matrix_set(A, (size_t)r, j, gsl_matrix_get(dB, j - i0, order));
        if (order == 0) gsl_vector_set(rhs, (size_t)r, y[r - 2]);
    }
    int sign;
    assert_int_equal(gsl_linalg_LU_decomp(A, perm, &sign), 0);
    assert_int_equal(gsl_linalg_LU_solve(A, perm, rhs, c), 0);
    tlbf_quintic_spline s;
    tlbf_error err;
    assert_int_equal(tlbf_quintic_spline_fit(&s, N, x, y, &err), 0);
    double worst[K] = {0};
    for (int k = 0; k <= 400; ++k) {
        double t = x[0] + (x[N - 1] - x[0]) * k / 400.0;
        t = fmin(t, x[N - 1] - 1e-9); /* GSL evaluates the last piece from the left */
        size_t i0, i1;
        assert_int_equal(gsl_bspline_deriv_eval_nonzero(t, K - 1, dB, &i0, &i1, bw), 0);
        for (int d = 0; d < K; ++d) {
            double v = 0;
            for (size_t j = i0; j <= i1; ++j)
                v += gsl_vector_get(c, j) * gsl_matrix_get(dB, j - i0, (size_t)d);
            worst[d] = fmax(worst[d], fabs(tlbf_quintic_spline_eval(&s, t, d) - v));
        }
    }
    print_message("tlbf vs GSL B-splines, max |difference| of derivatives 0..5: %.1e %.1e %.1e "
                  "%.1e %.1e %.1e\n",
                  worst[0], worst[1], worst[2], worst[3], worst[4], worst[5]);
    for (int d = 0; d < K; ++d)
        assert_near(worst[d], 0.0, 1e-11 * pow(10.0, d));
    tlbf_quintic_spline_free(&s);
    gsl_permutation_free(perm);
    gsl_matrix_free(dB);
    gsl_matrix_free(A);
    gsl_vector_free(c);
    gsl_vector_free(rhs);
    gsl_vector_free(brk);
    gsl_bspline_free(bw);
}

/* The whole filtered pipeline (pad, resample, low-pass, spline, derivatives)
 * counts its spline work; eight times the rows must cost eight times the work
 * (within 1%: the fixed part is a few evaluations). */
static void test_invdyn_kinematics_work_is_linear(void **state)
{
    (void)state;
    static const int rows[] = {1000, 8000};
    long work[2];
    int n_times[2];
    for (int k = 0; k < 2; ++k) {
        tlbf_table m;
        sine_motion(&m, rows[k], 120.0);
        const int cols[] = {0}, rot[] = {1};
        tlbf_invdyn_options o = {.lowpass_hz = 6.0, .source = "sine.mot"};
        tlbf_kinematics kin;
        tlbf_error err;
        assert_int_equal(tlbf_invdyn_kinematics(&m, 1, cols, rot, &o, &kin, &err), 0);
        work[k] = kin.work;
        n_times[k] = kin.n_times;
        /* a long run is as right as a short one: q'' of the sine (closed form,
         * 0.5 Hz is far below the 6 Hz cut-off) in the middle of the motion */
        int mid = kin.n_times / 2;
        double t = kin.time[mid], w = 2 * PI * 0.5;
        assert_near(kin.qdd[mid], -30.0 * PI / 180.0 * w * w * sin(w * t), 1e-3);
        tlbf_kinematics_free(&kin);
        tlbf_table_free(&m);
    }
    print_message("spline work: %ld for %d rows, %ld for %d rows (ratio %.4f, rows ratio 8)\n",
                  work[0], rows[0], work[1], rows[1], (double)work[1] / (double)work[0]);
    assert_int_equal(n_times[1] > 7 * n_times[0], 1);
    assert_near_rel((double)work[1] / (double)work[0], 8.0, 0.01, 1.0);
}

/* ------------------------------------------------ low-pass cut-off */

/* 59 Hz at 120 Hz sampling used to run and give forces a thousand times too
 * large; now any cut-off at or above 0.9 x Nyquist is refused, naming the
 * numbers. Below it the filter runs. */
static void test_cutoff_near_nyquist_refused(void **state)
{
    (void)state;
    tlbf_table m;
    sine_motion(&m, 121, 120.0);
    const int cols[] = {0}, rot[] = {1};
    tlbf_kinematics kin;
    tlbf_error err;
    tlbf_invdyn_options o = {.lowpass_hz = 59.0, .source = "walk.mot"};
    assert_int_equal(tlbf_invdyn_kinematics(&m, 1, cols, rot, &o, &kin, &err), TLBF_EINVAL);
    print_message("%s\n", err.message);
    assert_string_equal(err.message,
                        "walk.mot: low-pass cut-off 59 Hz is too close to the Nyquist frequency "
                        "60 Hz of the motion (sampled at 120 Hz, every 0.00833333 s, after "
                        "resampling): it must be below 54 Hz (0.9 of Nyquist)");
    o.lowpass_hz = 75.0;
    assert_int_equal(tlbf_invdyn_kinematics(&m, 1, cols, rot, &o, &kin, &err), TLBF_EINVAL);
    assert_non_null(strstr(err.message,
                           "walk.mot: low-pass cut-off 75 Hz is at or above the "
                           "Nyquist frequency 60 Hz"));
    o.lowpass_hz = 50.0;
    assert_int_equal(tlbf_invdyn_kinematics(&m, 1, cols, rot, &o, &kin, &err), 0);
    /* far below the cut-off the filter passes the sine: closed-form q'' */
    int mid = kin.n_times / 2;
    double w = 2 * PI * 0.5;
    assert_near(kin.qdd[mid], -30.0 * PI / 180.0 * w * w * sin(w * kin.time[mid]), 1e-3);
    tlbf_kinematics_free(&kin);
    tlbf_table_free(&m);

    /* the CLI refuses non-positive cut-offs with the value */
    char cmd[4096], *out = NULL;
    snprintf(cmd, sizeof cmd, "'%s' invdyn '%s' x.mot --lowpass 0 --out y.sto", tlbf_test_exe(),
             tlbf_test_source("models/shoulder_desapio13.json"));
    assert_int_equal(tlbf_test_run(cmd, &out), 2);
    assert_non_null(strstr(out,
                           "tlbf: error: invdyn: --lowpass must be a positive frequency in "
                           "Hz, not '0'"));
    free(out);
}

/* ------------------------------------------------ numbers in motion files */

static void expect_parse_error(const char *name, const char *text, const char *message_tail)
{
    const char *p = write_file(name, text);
    tlbf_table t;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(p, &t, &err), TLBF_EPARSE);
    char want[8192];
    snprintf(want, sizeof want, "%s%s", p, message_tail);
    print_message("%s\n", err.message);
    assert_string_equal(err.message, want);
    assert_null(t.data);
}

static void test_numbers_must_be_decimal(void **state)
{
    (void)state;
    const char *head = "m\nversion=1\ninDegrees=yes\nendheader\ntime\tq1\tq2\n0\t1\t2\n";
    char text[1024];
    static const struct {
        const char *token, *tail;
    } cases[] = {
        {"0x10",
         ":7: column 'q2': bad number '0x10' (numbers must be decimal: hex, inf and nan "
         "are not accepted)"},
        {"inf",
         ":7: column 'q2': bad number 'inf' (numbers must be decimal: hex, inf and nan "
         "are not accepted)"},
        {"-Infinity",
         ":7: column 'q2': bad number '-Infinity' (numbers must be decimal: hex, "
         "inf and nan are not accepted)"},
        {"nan",
         ":7: column 'q2': bad number 'nan' (numbers must be decimal: hex, inf and nan "
         "are not accepted)"},
        {"1e400", ":7: column 'q2': bad number '1e400' (beyond the range of a double)"},
        {"1.2.3", ":7: column 'q2': bad number '1.2.3'"},
        {"1e", ":7: column 'q2': bad number '1e'"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; ++k) {
        snprintf(text, sizeof text, "%s0.1\t3\t%s\n", head, cases[k].token);
        expect_parse_error("num.mot", text, cases[k].tail);
    }
    /* decimal forms OpenSim writes are all accepted, with their values */
    snprintf(text, sizeof text, "%s0.1\t-.5\t+2.5E-3\n0.2\t7.\t1e+2\n", head);
    tlbf_table t;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(write_file("ok.mot", text), &t, &err), 0);
    assert_int_equal(t.n_rows, 3);
    assert_near(t.data[2], -0.5, 0);
    assert_near(t.data[3], 2.5e-3, 0);
    assert_near(t.data[4], 7.0, 0);
    assert_near(t.data[5], 100.0, 0);
    assert_int_equal(t.line[2], 8);
    tlbf_table_free(&t);
}

/* ------------------------------------------------ absurd values, folders */

/* The shipped shoulder (13 unlocked coordinates) with a motion that holds
 * 1e308 in row 32: the error names the file, its line and the column. */
static void test_absurd_value_has_its_line(void **state)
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
    size_t cap = 65536, len = 0;
    char *text = malloc(cap);
    assert_non_null(text);
    len += (size_t)snprintf(text + len, cap - len, "m\nversion=1\ninDegrees=yes\nendheader\ntime");
    for (int i = 0; i < n; ++i)
        len += (size_t)snprintf(text + len, cap - len, "\t%s", tlbf_system_coordinate_name(sys, i));
    len += (size_t)snprintf(text + len, cap - len, "\n");
    for (int r = 1; r <= 40; ++r) { /* row r is on line 5 + r */
        len += (size_t)snprintf(text + len, cap - len, "%.2f", 0.01 * (r - 1));
        for (int i = 0; i < n; ++i)
            len += (size_t)snprintf(text + len, cap - len, "\t%s",
                                    r == 32 && i == 6 ? "1e308" : "0.5");
        len += (size_t)snprintf(text + len, cap - len, "\n");
    }
    const char *p = write_file("absurd.mot", text);
    free(text);
    tlbf_table m, out;
    assert_int_equal(tlbf_table_read(p, &m, &err), 0);
    tlbf_invdyn_options o = {.lowpass_hz = 6.0, .source = p};
    assert_int_equal(tlbf_invdyn_run(sys, &m, &o, &out, NULL, &err), TLBF_EINVAL);
    char want[8192];
    snprintf(want, sizeof want,
             "%s:37: column '%s': value 1e+308 (time 0.31) is not a plausible coordinate "
             "(|value| > 1e+06 degrees or metres)",
             p, tlbf_system_coordinate_name(sys, 6));
    print_message("%s\n", err.message);
    assert_string_equal(err.message, want);

    /* a table built in memory has no lines: the time is named instead */
    m.data[(size_t)4 * m.n_cols + 2] = NAN;
    m.data[(size_t)31 * m.n_cols + 6] = 0.5;
    free(m.line);
    m.line = NULL;
    o.source = "memory";
    assert_int_equal(tlbf_invdyn_run(sys, &m, &o, &out, NULL, &err), TLBF_EINVAL);
    snprintf(want, sizeof want,
             "memory: time 0.04: column '%s': value nan (time 0.04) is not a plausible "
             "coordinate (|value| > 1e+06 degrees or metres)",
             tlbf_system_coordinate_name(sys, 2));
    assert_string_equal(err.message, want);
    tlbf_table_free(&m);
    tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
}

static void test_directory_and_full_paths(void **state)
{
    (void)state;
    const char *dir = tmp_path("motions.mot");
    assert_int_equal(mkdir(dir, 0777), 0);
    tlbf_table t;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(dir, &t, &err), TLBF_EIO);
    char want[9000];
    snprintf(want, sizeof want, "%s: is a directory, not a motion file", dir);
    assert_string_equal(err.message, want);

    /* a file in a sub-folder is named with its whole path, as given */
    char sub[4200];
    snprintf(sub, sizeof sub, "%s/../motions.mot/./short.mot", dir);
    FILE *f = fopen(sub, "w");
    assert_non_null(f);
    fputs("m\nendheader\ntime\tq\n0\t1\t2\n", f);
    fclose(f);
    assert_int_equal(tlbf_table_read(sub, &t, &err), TLBF_EPARSE);
    snprintf(want, sizeof want, "%s:4: long row: 3 values for 2 columns", sub);
    assert_string_equal(err.message, want);

    /* the CLI says the same about a folder */
    char cmd[12000], *out = NULL;
    snprintf(cmd, sizeof cmd, "'%s' invdyn '%s' '%s' --out '%s'", tlbf_test_exe(),
             tlbf_test_source("models/shoulder_desapio13.json"), dir, tmp_path("f.sto"));
    assert_int_equal(tlbf_test_run(cmd, &out), 1);
    snprintf(want, sizeof want, "tlbf: error: %s: is a directory, not a motion file\n", dir);
    assert_non_null(strstr(out, want));
    free(out);
}

/* --out naming the motion (or the model) itself, under any spelling, is
 * refused before anything is read, and the input is left untouched. */
static void test_out_onto_input_refused(void **state)
{
    (void)state;
    const char *text = "m\nendheader\ntime\tq\n0\t1\n";
    const char *motion = write_file("in.mot", text);
    char alias[4200], link[4200];
    snprintf(alias, sizeof alias, "%s/./in.mot", tlbf_test_tmpdir());
    snprintf(link, sizeof link, "%s/link.mot", tlbf_test_tmpdir());
    assert_int_equal(symlink(motion, link), 0);
    const char *model = tlbf_test_source("models/shoulder_desapio13.json");
    const char *outs[] = {motion, alias, link};
    for (int k = 0; k < 3; ++k) {
        char cmd[16000], *out = NULL, want[9000];
        snprintf(cmd, sizeof cmd, "'%s' invdyn '%s' '%s' --out '%s'", tlbf_test_exe(), model,
                 motion, outs[k]);
        assert_int_equal(tlbf_test_run(cmd, &out), 2);
        snprintf(want, sizeof want,
                 "tlbf: error: invdyn: --out %s is the motion file %s itself: writing the forces "
                 "would overwrite it; choose another output file",
                 outs[k], motion);
        assert_non_null(strstr(out, want));
        free(out);
    }
    char cmd[16000], *out = NULL;
    snprintf(cmd, sizeof cmd, "'%s' invdyn '%s' '%s' --out '%s/../models/%s'", tlbf_test_exe(),
             model, motion, tlbf_test_source("models"), "shoulder_desapio13.json");
    assert_int_equal(tlbf_test_run(cmd, &out), 2);
    assert_non_null(strstr(out, "is the model file"));
    free(out);
    FILE *f = fopen(motion, "r");
    char back[256] = "";
    assert_non_null(f);
    size_t got = fread(back, 1, sizeof back - 1, f);
    fclose(f);
    back[got] = '\0';
    assert_string_equal(back, text);
}

/* ------------------------------------------------ demo without its data */

static void test_demo_step_without_data_fails(void **state)
{
    (void)state;
    char cmd[4096], *out = NULL;
    snprintf(cmd, sizeof cmd, "TLBF_REFERENCE_DATA='%s/none' '%s' demo --only reference",
             tlbf_test_tmpdir(), tlbf_test_exe());
    assert_int_equal(tlbf_test_run(cmd, &out), 1);
    char want[4500];
    snprintf(want, sizeof want,
             "tlbf: error: demo: step 'reference': the reference data folder %s/none was not "
             "found; set TLBF_REFERENCE_DATA to the folder that holds arm26/arm26.osim",
             tlbf_test_tmpdir());
    assert_non_null(strstr(out, want));
    assert_non_null(strstr(out, "tlbf demo: 0 passed, 1 failed, 0 skipped"));
    free(out);
}

/* ------------------------------------------------ --help examples */

/* Every subcommand's --help ends with an example; run it from the source
 * root as printed, except that "build/tlbf" is the program under test (the
 * build folder may have another name), "/tmp/" is this test's folder (so
 * parallel runs do not share files) and LeakSanitizer is told about
 * fontconfig. Examples reading ../shared/data are
 * skipped when it is absent. */
static void test_help_examples_run(void **state)
{
    (void)state;
    static const char *commands[] = {"demo",   "info",    "check",   "simulate", "convert",
                                     "invdyn", "qpsolve", "qpbench", "mesh",   "momentarms",
                                     "forward", "effort", "so", "posture", "study", "scene", "render", "view"};
    char root[4096]; /* tlbf_test_source returns a buffer the next call reuses */
    snprintf(root, sizeof root, "%s", tlbf_test_source("."));
    for (size_t k = 0; k < sizeof commands / sizeof commands[0]; ++k) {
        char cmd[8192], *help = NULL;
        snprintf(cmd, sizeof cmd, "'%s' %s --help", tlbf_test_exe(), commands[k]);
        assert_int_equal(tlbf_test_run(cmd, &help), 0);
        const char *mark = "Example (from the project's root):\n  ";
        const char *at = strstr(help, mark);
        if (!at) print_message("no example in 'tlbf %s --help'\n", commands[k]);
        assert_non_null(at);
        at += strlen(mark);
        char example[4096];
        size_t len = strcspn(at, "\n");
        assert_true(len < sizeof example);
        memcpy(example, at, len);
        example[len] = '\0';
        free(help);
        assert_int_equal(strncmp(example, "build/tlbf ", 11), 0);
        char data[4200];
        snprintf(data, sizeof data, "%s/../shared/data/arm26/arm26.osim", root);
        if (strstr(example, "../shared/data") && access(data, R_OK) != 0) {
            print_message("skipped (no ../shared/data): %s\n", example);
            continue;
        }
        /* rebuild the command line with the two substitutions */
        char run[16384];
        /* under LeakSanitizer, fontconfig (PNG figures through cairo) keeps its
         * cache until exit: suppress exactly that, as test_qp_cli does */
        int n = snprintf(
            run, sizeof run, "cd '%s' && LSAN_OPTIONS=suppressions='%s':print_suppressions=0 '%s'",
            root, tlbf_test_source("tests/data/qp/lsan_fontconfig.supp"), tlbf_test_exe());
        for (const char *p = example + 10; *p && n < (int)sizeof run - 512;) {
            if (!strncmp(p, "/tmp/", 5)) {
                n += snprintf(run + n, sizeof run - (size_t)n, "%s/", tlbf_test_tmpdir());
                p += 5;
            } else {
                run[n++] = *p++;
                run[n] = '\0';
            }
        }
        char *out = NULL;
        int rc = tlbf_test_run(run, &out);
        print_message("tlbf %s example: exit %d: %s\n", commands[k], rc, example);
        if (rc) print_message("%s\n", out ? out : "");
        free(out);
        assert_int_equal(rc, 0);
    }
}

/* simulate MODEL --out MODEL (through another spelling) is refused and the
 * model is intact; a folder given to qpsolve is named as a folder. */
static void test_simulate_out_onto_model_and_qp_folder(void **state)
{
    (void)state;
    char model[4200], alias[4200], cmd[16000], *out = NULL, want[9000];
    snprintf(model, sizeof model, "%s/sim_model.json", tlbf_test_tmpdir());
    snprintf(alias, sizeof alias, "%s/./sim_model.json", tlbf_test_tmpdir());
    snprintf(cmd, sizeof cmd, "cp '%s' '%s'", tlbf_test_source("tests/data/models/arm2.json"),
             model);
    assert_int_equal(tlbf_test_run(cmd, NULL), 0);
    snprintf(cmd, sizeof cmd, "'%s' simulate '%s' --out '%s' --duration 0.01", tlbf_test_exe(),
             model, alias);
    assert_int_equal(tlbf_test_run(cmd, &out), 2);
    snprintf(want, sizeof want,
             "tlbf: error: simulate: --out %s is the model file %s itself: writing the states "
             "would overwrite it; choose another output file",
             alias, model);
    assert_non_null(strstr(out, want));
    free(out);
    snprintf(cmd, sizeof cmd, "cmp -s '%s' '%s'", model,
             tlbf_test_source("tests/data/models/arm2.json"));
    assert_int_equal(tlbf_test_run(cmd, NULL), 0);

    snprintf(cmd, sizeof cmd, "'%s' qpsolve '%s'", tlbf_test_exe(), tlbf_test_tmpdir());
    assert_int_equal(tlbf_test_run(cmd, &out), 1);
    snprintf(want, sizeof want, "tlbf: error: %s: is a directory, not a QP problem file",
             tlbf_test_tmpdir());
    assert_non_null(strstr(out, want));
    free(out);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_spline_work_is_linear),
        cmocka_unit_test(test_spline_matches_gsl_bspline),
        cmocka_unit_test(test_invdyn_kinematics_work_is_linear),
        cmocka_unit_test(test_cutoff_near_nyquist_refused),
        cmocka_unit_test(test_numbers_must_be_decimal),
        cmocka_unit_test(test_absurd_value_has_its_line),
        cmocka_unit_test(test_directory_and_full_paths),
        cmocka_unit_test(test_out_onto_input_refused),
        cmocka_unit_test(test_simulate_out_onto_model_and_qp_folder),
        cmocka_unit_test(test_demo_step_without_data_fails),
        cmocka_unit_test(test_help_examples_run),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
