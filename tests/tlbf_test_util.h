/* tlbf_test_util.h - shared helpers for the cmocka tests. */
#ifndef TLBF_TEST_UTIL_H
#define TLBF_TEST_UTIL_H

#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>

/* Path of a file in the reference data folder (../shared/data), or NULL when
 * that folder is absent; the caller then skips (tlbf_test_skip_no_data). */
const char *tlbf_test_data(const char *relative);
/* Path of a file in the source tree (models/, tests/data/). */
const char *tlbf_test_source(const char *relative);
/* Path of the built tlbf program. */
const char *tlbf_test_exe(void);
/* A fresh temporary directory for the test's output files. */
const char *tlbf_test_tmpdir(void);
/* Run a shell command, capturing stdout+stderr into *output (malloc'd, may be
 * NULL); returns the exit status. */
int tlbf_test_run(const char *command, char **output);
/* max |a - b| / max(scale, max|b|) */
double tlbf_test_rel_diff(const double *a, const double *b, size_t n, double scale);

/* Skip a test, saying why, when the reference data is not there. */
#define TLBF_REQUIRE_DATA(path_var, relative)                                   \
    const char *path_var = tlbf_test_data(relative);                            \
    if (!path_var) {                                                             \
        print_message("skipped: reference data %s not found "                    \
                      "(set TLBF_REFERENCE_DATA)\n", relative);                  \
        skip();                                                                  \
    }

/* Fail, printing both values, their difference and the tolerance, unless
 * |actual - expected| <= tol (NaN fails). Use it instead of
 * assert_true(fabs(a - b) < t), which says nothing useful when it fails. */
#define assert_near(actual, expected, tol)                                      \
    tlbf_test_assert_near((actual), (expected), (tol), #actual, #expected,       \
                          __FILE__, __LINE__)
/* Same with a relative tolerance: |a - e| <= tol * max(|e|, floor). */
#define assert_near_rel(actual, expected, tol, floor)                           \
    tlbf_test_assert_near((actual), (expected),                                  \
                          (tol) * tlbf_test_max2(fabs((double)(expected)), (floor)), \
                          #actual, #expected, __FILE__, __LINE__)
void tlbf_test_assert_near(double actual, double expected, double tol, const char *a_text,
                           const char *e_text, const char *file, int line);
static inline double tlbf_test_max2(double a, double b) { return a > b ? a : b; }

#endif
