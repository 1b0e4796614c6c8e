/* test_sto.c - OpenSim storage files: both header generations read from
 * OpenSim's own outputs, exact round trips, the streaming writer (including
 * a file left by a run that stopped early) and the error messages. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"
#include "tlbf_io.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *tmp_path(const char *name)
{
    static char buf[4][4096];
    static int k;
    char *p = buf[k++ % 4];
    snprintf(p, 4096, "%s/%s", tlbf_test_tmpdir(), name);
    return p;
}

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

/* The value printed in the file at (row, column) by a second, independent
 * parse: sscanf over the raw text line. */
static double raw_value(const char *path, int data_line_index, int column)
{
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    char line[65536];
    int in_data = -2; /* -2 header, -1 label line, >= 0 data rows */
    double v = NAN;
    while (fgets(line, sizeof line, f)) {
        if (in_data == -2) {
            if (strncmp(line, "endheader", 9) == 0) in_data = -1;
            continue;
        }
        if (in_data == -1) {
            in_data = 0;
            continue;
        }
        if (in_data == data_line_index) {
            char *p = line;
            for (int c = 0; c <= column; ++c)
                v = strtod(p, &p);
            break;
        }
        in_data++;
    }
    fclose(f);
    return v;
}

/* ---------------------------------------------------------- reading */

static void test_read_opensim4_degrees(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(path,
                      "arm26/reference_results_opensim-models/InverseKinematics/"
                      "arm26_InverseKinematics.mot");
    tlbf_table t;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(path, &t, &err), 0);
    assert_string_equal(t.name, "Coordinates");
    assert_int_equal(t.in_degrees, 1);
    assert_int_equal(t.n_rows, 121);
    assert_int_equal(t.n_cols, 2);
    assert_string_equal(t.labels[0], "r_shoulder_elev");
    assert_string_equal(t.labels[1], "r_elbow_flex");
    assert_int_equal(tlbf_table_find(&t, "r_elbow_flex"), 1);
    assert_int_equal(tlbf_table_find(&t, "time"), -1);
    /* First and a later row, against the file's own text. */
    assert_near(t.time[0], 0.0, 1e-15);
    assert_near(t.data[0], (-0.03394423), 1e-15);
    assert_near(t.data[1], (-0.05440752), 1e-15);
    for (int r = 0; r < t.n_rows; r += 17)
        for (int c = 0; c < 3; ++c) {
            double expect = raw_value(path, r, c);
            double got = c == 0 ? t.time[r] : t.data[r * 2 + c - 1];
            assert_true(got == expect);
        }
    tlbf_table_free(&t);
}

static void test_read_opensim4_free_text_header(void **state)
{
    (void)state;
    /* A header with a free-text line and the embedded SIMM header. */
    TLBF_REQUIRE_DATA(path,
                      "arm26/reference_results_opensim-models/ForwardDynamics/"
                      "PhysiologicalResults/arm26_states_degrees.mot");
    tlbf_table t;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(path, &t, &err), 0);
    assert_int_equal(t.in_degrees, 1);
    assert_int_equal(t.n_rows, 348);
    assert_int_equal(t.n_cols, 16);
    assert_near(t.time[2], 0.00379746, 1e-15);
    assert_near(t.data[2 * 16 + 1], 0.01424909, 1e-15);
    tlbf_table_free(&t);
}

static void test_read_old_header(void **state)
{
    (void)state;
    /* Holzbaur's file: "name / nRows= / nColumns= / endheader", no version
     * and no inDegrees line. */
    TLBF_REQUIRE_DATA(path, "holzbaur2005_upper_limb/std_upper_limb_Actuation_force.sto");
    tlbf_table t;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(path, &t, &err), 0);
    assert_string_equal(t.name, "ActuatorForces");
    assert_int_equal(t.in_degrees, 0);
    assert_int_equal(t.n_rows, 527);
    assert_int_equal(t.n_cols, 50);
    assert_string_equal(t.labels[0], "DELT1");
    assert_near(t.data[0], 94.53542415629057416027, 1e-12);
    assert_near(t.time[1], 0.00110539816559063436, 1e-18);
    int last = t.n_rows - 1;
    assert_true(t.data[(size_t)last * 50 + 49] == raw_value(path, last, 50));
    tlbf_table_free(&t);
}

static void test_read_old_header_synthetic(void **state)
{
    (void)state;
    /* Space-separated labels and numbers, CRLF line ends, inDegrees=no. */
    const char *p = tmp_path("old.mot");
    write_text(p,
               "walk\r\nnRows=3\r\nnColumns=3\r\ninDegrees=no\r\nendheader\r\n"
               "time hip knee\r\n0 1.5 -2\r\n0.5   1e-3\t7\r\n\r\n1.0 2 3\r\n");
    tlbf_table t;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(p, &t, &err), 0);
    assert_int_equal(t.n_rows, 3);
    assert_int_equal(t.n_cols, 2);
    assert_string_equal(t.labels[1], "knee");
    assert_true(t.data[2] == 1e-3 && t.data[3] == 7.0 && t.time[2] == 1.0);
    tlbf_table_free(&t);
}

/* OpenSim's unit rule (Storage.cpp): a header without version= >= 1 is
 * SIMM-era, and a SIMM-era .mot is in degrees even if it says inDegrees=no;
 * whenever the header does not settle the unit, a note says what was
 * assumed. */
static void test_unit_rule(void **state)
{
    (void)state;
    static const struct {
        const char *file, *header;
        int degrees;
        const char *note; /* NULL: no note */
    } cases[] = {
        {"simm.mot", "walk\nnRows=1\nnColumns=2\nendheader\n", 1,
         "simm.mot: angles read as degrees: the header has no version= line, so this is a "
         "SIMM-era motion file, and OpenSim reads those in degrees"},
        {"simm_no.mot", "walk\nnRows=1\nnColumns=2\ninDegrees=no\nendheader\n", 1,
         "(its inDegrees=no is overridden, as OpenSim does)"},
        {"simm.sto", "walk\nnRows=1\nnColumns=2\nendheader\n", 0,
         "simm.sto: angles read as radians: the header has no inDegrees line and the file is "
         "not a .mot"},
        {"v1.mot", "walk\nversion=1\nendheader\n", 0,
         "v1.mot: angles read as radians: the header has no inDegrees line"},
        {"v1deg.mot", "walk\nversion=1\ninDegrees=yes\nendheader\n", 1, NULL},
        {"v1rad.sto", "walk\nversion=1\ninDegrees=no\nendheader\n", 0, NULL},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; ++k) {
        char text[512];
        snprintf(text, sizeof text, "%stime\tq\n0\t90\n", cases[k].header);
        const char *p = tmp_path(cases[k].file);
        write_text(p, text);
        tlbf_table t;
        tlbf_error err;
        assert_int_equal(tlbf_table_read(p, &t, &err), 0);
        print_message("%s: in_degrees %d, note: %s\n", cases[k].file, t.in_degrees,
                      t.unit_note ? t.unit_note : "(none)");
        assert_int_equal(t.in_degrees, cases[k].degrees);
        if (cases[k].note) {
            assert_non_null(t.unit_note);
            assert_non_null(strstr(t.unit_note, cases[k].note));
        } else {
            assert_null(t.unit_note);
        }
        tlbf_table_free(&t);
    }
    /* a bad version value is an error with its line */
    const char *p = tmp_path("badversion.sto");
    write_text(p, "walk\nversion=one\nendheader\ntime\tq\n0\t1\n");
    tlbf_table t;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(p, &t, &err), TLBF_EPARSE);
    assert_non_null(strstr(err.message, "badversion.sto:2: bad version value 'one'"));
}

/* ------------------------------------------------------- round trips */

static void test_round_trip(void **state)
{
    (void)state;
    const char *labels[] = {"a_moment", "b force", "c"};
    tlbf_table t, u;
    tlbf_error err;
    assert_int_equal(tlbf_table_init(&t, "Round trip", 3, labels, 1, &err), 0);
    double x = 0.1;
    for (int r = 0; r < 500; ++r) {
        double row[3] = {sin(x) * 1e-7, exp(x) * 1e5, 1.0 / 3.0 + r};
        assert_int_equal(tlbf_table_append(&t, x, row, &err), 0);
        x += 0.001 * (1.0 + 0.3 * sin(r));
    }
    const char *p = tmp_path("rt.sto");
    assert_int_equal(tlbf_table_write(p, &t, &err), 0);
    assert_int_equal(tlbf_table_read(p, &u, &err), 0);
    assert_string_equal(u.name, "Round trip");
    assert_int_equal(u.in_degrees, 1);
    assert_int_equal(u.n_rows, 500);
    assert_int_equal(u.n_cols, 3);
    assert_string_equal(u.labels[1], "b force"); /* tab-separated labels keep spaces */
    assert_memory_equal(u.time, t.time, 500 * sizeof(double));
    assert_memory_equal(u.data, t.data, 1500 * sizeof(double));
    tlbf_table_free(&u);

    /* The header is OpenSim 4's: nColumns counts time. */
    FILE *f = fopen(p, "r");
    char line[256];
    assert_non_null(fgets(line, sizeof line, f));
    assert_string_equal(line, "Round trip\n");
    assert_non_null(fgets(line, sizeof line, f));
    assert_string_equal(line, "version=1\n");
    assert_non_null(fgets(line, sizeof line, f));
    assert_int_equal(atoi(line + 6), 500);
    assert_non_null(fgets(line, sizeof line, f));
    assert_string_equal(line, "nColumns=4\n");
    assert_non_null(fgets(line, sizeof line, f));
    assert_string_equal(line, "inDegrees=yes\n");
    assert_non_null(fgets(line, sizeof line, f));
    assert_string_equal(line, "endheader\n");
    assert_non_null(fgets(line, sizeof line, f));
    assert_string_equal(line, "time\ta_moment\tb force\tc\n");
    fclose(f);
    tlbf_table_free(&t);
}

static void test_round_trip_reference_file(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(path,
                      "arm26/reference_results_opensim-models/InverseDynamics/"
                      "FilteredResults/arm26_InverseDynamics.sto");
    tlbf_table t, u;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(path, &t, &err), 0);
    assert_below(t.time[0], 0); /* OpenSim's resampled grid starts at -2e-7 */
    const char *p = tmp_path("id.sto");
    assert_int_equal(tlbf_table_write(p, &t, &err), 0);
    assert_int_equal(tlbf_table_read(p, &u, &err), 0);
    assert_int_equal(u.n_rows, t.n_rows);
    assert_memory_equal(u.data, t.data, (size_t)t.n_rows * (size_t)t.n_cols * sizeof(double));
    assert_string_equal(u.labels[0], "r_shoulder_elev_moment");
    tlbf_table_free(&t);
    tlbf_table_free(&u);
}

static void test_streaming_writer(void **state)
{
    (void)state;
    const char *labels[] = {"q", "u"};
    const char *p = tmp_path("stream.sto");
    tlbf_sto_writer w;
    tlbf_error err;
    assert_int_equal(tlbf_sto_writer_open(&w, p, "states", 2, labels, 0, &err), 0);
    for (int r = 0; r < 1234; ++r) {
        double row[2] = {r * 0.5, -r / 7.0};
        assert_int_equal(tlbf_sto_writer_row(&w, r * 0.01, row, &err), 0);
        if (r == 99) {
            /* Mid-run, the rows written so far are already on disk (the
             * header still says nRows=0, which readers ignore). */
            tlbf_table mid;
            assert_int_equal(tlbf_table_read(p, &mid, &err), 0);
            assert_int_equal(mid.n_rows, 100);
            assert_true(mid.data[99 * 2 + 1] == -99 / 7.0);
            tlbf_table_free(&mid);
        }
    }
    assert_int_equal(tlbf_sto_writer_close(&w, &err), 0);
    tlbf_table t;
    assert_int_equal(tlbf_table_read(p, &t, &err), 0);
    assert_int_equal(t.n_rows, 1234);
    assert_true(t.time[1233] == 1233 * 0.01);
    assert_true(t.data[1233 * 2 + 1] == -1233 / 7.0);
    tlbf_table_free(&t);
    /* nRows was patched in place. */
    FILE *f = fopen(p, "r");
    char line[256];
    assert_non_null(fgets(line, sizeof line, f));
    assert_non_null(fgets(line, sizeof line, f));
    assert_non_null(fgets(line, sizeof line, f));
    assert_int_equal(strncmp(line, "nRows=1234", 10), 0);
    assert_int_equal(atoi(line + 6), 1234);
    fclose(f);
}

/* ------------------------------------------------------------ errors */

static void expect_error(const char *file, const char *text, int code, const char *needle)
{
    const char *p = tmp_path(file);
    write_text(p, text);
    tlbf_table t;
    tlbf_error err;
    tlbf_error_clear(&err);
    int rc = tlbf_table_read(p, &t, &err);
    if (rc != code || !strstr(err.message, needle))
        print_error("rc=%d message='%s' (wanted %d, '%s')\n", rc, err.message, code, needle);
    assert_int_equal(rc, code);
    assert_non_null(strstr(err.message, needle));
    assert_null(t.data);
    assert_int_equal(t.n_rows, 0);
}

static const char *HDR = "x\nversion=1\nnRows=3\nnColumns=3\ninDegrees=yes\nendheader\n"
                         "time\tq1\tq2\n";

static void test_errors(void **state)
{
    (void)state;
    char buf[1024];
    snprintf(buf, sizeof buf, "%s0\t1\t2\n0.1\t1\t2x\n", HDR);
    expect_error("bad.mot", buf, TLBF_EPARSE, "bad.mot:9: column 'q2': bad number '2x'");
    snprintf(buf, sizeof buf, "%s0\t1\t2\n0.1\t1\n", HDR);
    expect_error("short.mot", buf, TLBF_EPARSE, "short.mot:9: short row: 2 values for 3");
    snprintf(buf, sizeof buf, "%s0\t1\t2\t4\n", HDR);
    expect_error("long.mot", buf, TLBF_EPARSE, "long.mot:8: long row: 4 values for 3");
    snprintf(buf, sizeof buf, "%s0.29\t1\t2\n0.31\t1\t2\n0.30\t1\t2\n", HDR);
    expect_error("arm26_InverseKinematics.mot", buf, TLBF_EPARSE,
                 "arm26_InverseKinematics.mot:10: time 0.3 is not after the previous row's 0.31");
    snprintf(buf, sizeof buf, "%s0.1\t1\t2\n0.1\t1\t2\n", HDR);
    expect_error("dup.mot", buf, TLBF_EPARSE, "dup.mot:9: time 0.1 is not after");
    expect_error("noend.mot", "x\nversion=1\nnRows=1\ntime\tq\n0\t1\n", TLBF_EPARSE,
                 "noend.mot:5: no 'endheader' line");
    expect_error("deg.mot", "x\ninDegrees=maybe\nendheader\ntime\tq\n", TLBF_EPARSE,
                 "deg.mot:2: inDegrees must be 'yes' or 'no'");
    expect_error("cols.mot", "x\nnColumns=4\nendheader\ntime\tq\n0\t1\n", TLBF_EPARSE,
                 "cols.mot:4: 2 column labels but the header says nColumns=4");
    expect_error("notime.mot", "x\nendheader\nframe\tq\n0\t1\n", TLBF_EPARSE,
                 "notime.mot:3: the first column must be 'time'");
    expect_error("nolabels.mot", "x\nendheader\n\n", TLBF_EPARSE,
                 "no column labels after endheader");

    tlbf_table t;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(tmp_path("does-not-exist.sto"), &t, &err), TLBF_EIO);
    assert_non_null(strstr(err.message, "does-not-exist.sto: cannot open"));

    const char *bad_labels[] = {"ok", "tab\there"};
    assert_int_equal(tlbf_table_init(&t, "x", 2, bad_labels, 0, &err), 0);
    assert_int_equal(tlbf_table_write(tmp_path("tab.sto"), &t, &err), TLBF_EINVAL);
    assert_non_null(strstr(err.message, "contains a tab"));
    tlbf_table_free(&t);
}

/* Damaged files: every prefix of a valid file, and copies with bytes
 * overwritten at random, either read cleanly or fail with a parse error and
 * a message; never crash (this runs under ASan/UBSan in CI) or return a
 * half-filled table. */
static void test_damaged_files(void **state)
{
    (void)state;
    const char *good = "x\nversion=1\nnRows=4\nnColumns=3\ninDegrees=no\nendheader\n"
                       "time\tq1\tq2\n0\t1.5\t-2e-3\n0.1\t2\t3\n0.2\tnan\t4\n0.3\t5\t6\n";
    const size_t len = strlen(good);
    const char *p = tmp_path("damaged.sto");
    char buf[512];
    unsigned long seed = 12345;
    int ok = 0, failed = 0;
    for (size_t k = 0; k < len + 400; ++k) {
        size_t n = k < len ? k : len;
        memcpy(buf, good, n);
        if (k >= len) /* overwrite 1..3 bytes with arbitrary values */
            for (int j = 0; j < 1 + (int)(k % 3); ++j) {
                seed = seed * 6364136223846793005UL + 1442695040888963407UL;
                buf[(seed >> 33) % len] = (char)(seed >> 17);
            }
        FILE *f = fopen(p, "wb");
        assert_non_null(f);
        fwrite(buf, 1, n, f);
        fclose(f);
        tlbf_table t;
        tlbf_error err;
        tlbf_error_clear(&err);
        int rc = tlbf_table_read(p, &t, &err);
        if (rc == 0) {
            ok++;
            assert_true(t.n_cols >= 0 && t.n_rows >= 0);
            for (int r = 1; r < t.n_rows; ++r)
                assert_true(t.time[r] > t.time[r - 1]);
            tlbf_table_free(&t);
        } else {
            failed++;
            assert_below(rc, 0);
            assert_true(err.message[0] != '\0');
            assert_non_null(strstr(err.message, "damaged.sto"));
            assert_null(t.data);
            assert_null(t.labels);
        }
    }
    print_message("damaged files: %d read, %d rejected with a message\n", ok, failed);
    assert_true(ok > 0 && failed > 0);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_read_old_header_synthetic),
        cmocka_unit_test(test_unit_rule),
        cmocka_unit_test(test_round_trip),
        cmocka_unit_test(test_streaming_writer),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_damaged_files),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_read_opensim4_degrees),
        cmocka_unit_test(test_read_opensim4_free_text_header),
        cmocka_unit_test(test_read_old_header),
        cmocka_unit_test(test_round_trip_reference_file),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, NULL, NULL);
}
