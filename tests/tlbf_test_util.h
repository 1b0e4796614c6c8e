/* tlbf_test_util.h - shared helpers for the cmocka tests. */
#ifndef TLBF_TEST_UTIL_H
#define TLBF_TEST_UTIL_H

#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>

/* Exit status of a test program in which nothing failed but some tests were
 * skipped for lack of the reference data; CMake declares it the tests'
 * SKIP_RETURN_CODE, so ctest reports "Skipped" rather than "Passed". */
#define TLBF_TEST_EXIT_SKIPPED 77

/* Path of a file in the reference data folder (TLBF_REFERENCE_DATA at run
 * time, else the folder configured at build time, normally ../shared/data).
 * Never NULL: when the file is absent the current test is skipped, saying
 * which file and folder, or fails when TLBF_REQUIRE_REFERENCE_DATA=1 (CI).
 * Only tests of the reference group (tlbf_test_main) may call it; in the
 * data-free group it fails the test, so that group runs everywhere. */
#define tlbf_test_data(relative) tlbf_test_data_at((relative), __FILE__, __LINE__)
const char *tlbf_test_data_at(const char *relative, const char *file, int line);
/* Path of a file in the source tree (models/, tests/data/). */
const char *tlbf_test_source(const char *relative);
/* Path of the built tlbf program. */
const char *tlbf_test_exe(void);
/* A fresh temporary directory for the test's output files. */
const char *tlbf_test_tmpdir(void);
/* Run a shell command, capturing stdout+stderr into *output (malloc'd, may be
 * NULL); returns the exit status. */
int tlbf_test_run(const char *command, char **output);
/* Run `tlbf ARGS` (the program under test), returning the exit status;
 * stdout into *out and stderr into *errout apart (either may be NULL). */
int tlbf_test_run_tlbf(const char *args, char **out, char **errout);
/* The whole file, malloc'd and NUL-terminated (*len its size when len is not
 * NULL); NULL when it cannot be read. */
char *tlbf_test_read_file(const char *path, size_t *len);
/* The same, failing the test when the file cannot be read. */
char *tlbf_test_slurp(const char *path);
/* Fail unless the two files (or the files `names` in the two folders) are
 * byte for byte the same. */
void tlbf_test_assert_same_file(const char *a, const char *b);
void tlbf_test_assert_same_files(const char *dir_a, const char *dir_b, const char *const *names,
                                 int n);
/* max |a - b| / max(scale, max|b|) */
double tlbf_test_rel_diff(const double *a, const double *b, size_t n, double scale);

/* Declare path_var as the path of a reference-data file (see tlbf_test_data). */
#define TLBF_REQUIRE_DATA(path_var, relative) const char *path_var = tlbf_test_data(relative)

/* main() of a test program: runs the data-free group `tests` (tests that
 * must pass everywhere), or with the argument --reference the group
 * `reference_tests` (tests that need the reference data); CMake registers the
 * second as <program>_reference. Returns the exit status: 1 when a test
 * failed, TLBF_TEST_EXIT_SKIPPED when none failed but some were skipped,
 * else 0. */
#define tlbf_test_main(argc, argv, tests, reference_tests, setup, teardown)                        \
    tlbf_test_run_groups(                                                                          \
        (argc), (argv), (tests), sizeof(tests) / sizeof((tests)[0]), (reference_tests),            \
        sizeof(reference_tests) / sizeof((reference_tests)[0]), (setup), (teardown))
int tlbf_test_run_groups(int argc, char **argv, const struct CMUnitTest *tests, size_t n_tests,
                         const struct CMUnitTest *reference_tests, size_t n_reference,
                         CMFixtureFunction setup, CMFixtureFunction teardown);

/* Fail, printing both values, their difference and the tolerance, unless
 * |actual - expected| <= tol (NaN fails). Use it instead of
 * assert_true(fabs(a - b) < t), which says nothing useful when it fails. */
#define assert_near(actual, expected, tol)                                                         \
    tlbf_test_assert_near((actual), (expected), (tol), #actual, #expected, __FILE__, __LINE__)
/* Same with a relative tolerance: |a - e| <= tol * max(|e|, floor). */
#define assert_near_rel(actual, expected, tol, floor)                                              \
    tlbf_test_assert_near((actual), (expected),                                                    \
                          (tol)*tlbf_test_max2(fabs((double)(expected)), (floor)), #actual,        \
                          #expected, __FILE__, __LINE__)
void tlbf_test_assert_near(double actual, double expected, double tol, const char *a_text,
                           const char *e_text, const char *file, int line);
/* Fail, printing both values, unless actual < limit (NaN fails). Use it
 * instead of assert_true(worst < tol). */
#define assert_below(actual, limit)                                                                \
    tlbf_test_assert_below((actual), (limit), #actual, #limit, __FILE__, __LINE__)
void tlbf_test_assert_below(double actual, double limit, const char *a_text, const char *l_text,
                            const char *file, int line);
static inline double tlbf_test_max2(double a, double b)
{
    return a > b ? a : b;
}

#endif
