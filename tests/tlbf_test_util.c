/* tlbf_test_util.c - shared helpers for the cmocka tests. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static char path_buf[8][4096];
static int path_next;

static const char *stash(const char *a, const char *b)
{
    char *p = path_buf[path_next++ % 8];
    snprintf(p, 4096, "%s/%s", a, b);
    return p;
}

/* Which group tlbf_test_run_groups is running: the reference group may use
 * the reference data, the data-free group (and a program that does not use
 * tlbf_test_main, whose exit status could not report a skip) may not. */
static enum { GROUP_NONE, GROUP_DATA_FREE, GROUP_REFERENCE } running_group = GROUP_NONE;
static int skipped_for_data;

static const char *data_root(void)
{
    const char *root = getenv("TLBF_REFERENCE_DATA");
    return root && *root ? root : TLBF_REFERENCE_DATA_DIR;
}

const char *tlbf_test_data_at(const char *relative, const char *file, int line)
{
    if (running_group != GROUP_REFERENCE) {
        print_error("test needs reference data (%s) but is not in the program's reference "
                    "group: list it in reference_tests of tlbf_test_main\n",
                    relative);
        _fail(file, line);
    }
    const char *p = stash(data_root(), relative);
    struct stat st;
    if (stat(p, &st) == 0) return p;
    const char *require = getenv("TLBF_REQUIRE_REFERENCE_DATA");
    if (require && strcmp(require, "1") == 0) {
        print_error("reference data %s not found in %s, and TLBF_REQUIRE_REFERENCE_DATA=1 "
                    "forbids skipping (set TLBF_REFERENCE_DATA)\n",
                    relative, data_root());
        _fail(file, line);
    }
    print_message("skipped: reference data %s not found in %s (set TLBF_REFERENCE_DATA)\n",
                  relative, data_root());
    ++skipped_for_data;
    _skip(file, line);
    return NULL; /* not reached: _skip jumps out of the test */
}

int tlbf_test_run_groups(int argc, char **argv, const struct CMUnitTest *tests, size_t n_tests,
                         const struct CMUnitTest *reference_tests, size_t n_reference,
                         CMFixtureFunction setup, CMFixtureFunction teardown)
{
    int reference = argc == 2 && strcmp(argv[1], "--reference") == 0;
    if (argc > 2 || (argc == 2 && !reference)) {
        fprintf(stderr, "usage: %s [--reference]\n", argv[0]);
        return 2;
    }
    running_group = reference ? GROUP_REFERENCE : GROUP_DATA_FREE;
    int failed = reference
        ? _cmocka_run_group_tests("reference_tests", reference_tests, n_reference, setup, teardown)
        : _cmocka_run_group_tests("tests", tests, n_tests, setup, teardown);
    running_group = GROUP_NONE;
    if (failed) return 1;
    if (skipped_for_data) {
        print_message("%d test(s) skipped: reference data not found in %s\n", skipped_for_data,
                      data_root());
        return TLBF_TEST_EXIT_SKIPPED;
    }
    return 0;
}

const char *tlbf_test_source(const char *relative)
{
    return stash(TLBF_SOURCE_DIR, relative);
}

const char *tlbf_test_exe(void)
{
    const char *exe = getenv("TLBF_EXE");
    return exe && *exe ? exe : TLBF_BINARY_DIR "/tlbf";
}

char *tlbf_test_read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    char *text = NULL;
    long n = -1;
    if (fseek(f, 0, SEEK_END) == 0) n = ftell(f);
    if (n >= 0 && fseek(f, 0, SEEK_SET) == 0) text = malloc((size_t)n + 1);
    if (text && fread(text, 1, (size_t)n, f) != (size_t)n) {
        free(text);
        text = NULL;
    }
    fclose(f);
    if (!text) return NULL;
    text[n] = '\0';
    if (len) *len = (size_t)n;
    return text;
}

char *tlbf_test_slurp(const char *path)
{
    char *text = tlbf_test_read_file(path, NULL);
    if (!text) fail_msg("cannot read %s", path);
    return text;
}

void tlbf_test_assert_same_file(const char *a, const char *b)
{
    size_t na = 0, nb = 0;
    char *ta = tlbf_test_read_file(a, &na), *tb = tlbf_test_read_file(b, &nb);
    if (!ta || !tb) fail_msg("cannot read %s", ta ? b : a);
    if (na != nb || memcmp(ta, tb, na) != 0) fail_msg("%s and %s differ", a, b);
    free(ta);
    free(tb);
}

void tlbf_test_assert_same_files(const char *dir_a, const char *dir_b, const char *const *names,
                                 int n)
{
    for (int i = 0; i < n; ++i) {
        char a[4200], b[4200];
        snprintf(a, sizeof a, "%s/%s", dir_a, names[i]);
        snprintf(b, sizeof b, "%s/%s", dir_b, names[i]);
        tlbf_test_assert_same_file(a, b);
    }
}

const char *tlbf_test_tmpdir(void)
{
    static char dir[4096];
    if (!dir[0]) {
        const char *base = getenv("TMPDIR");
        snprintf(dir, sizeof dir, "%s/tlbf-test-XXXXXX", base && *base ? base : "/tmp");
        if (!mkdtemp(dir)) snprintf(dir, sizeof dir, "/tmp");
    }
    return dir;
}

int tlbf_test_run(const char *command, char **output)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "%s 2>&1", command);
    FILE *p = popen(cmd, "r");
    if (!p) return -1;
    size_t cap = 4096, len = 0;
    char *buf = malloc(cap);
    size_t got;
    while (buf && (got = fread(buf + len, 1, cap - len - 1, p)) > 0) {
        len += got;
        if (cap - len < 1024) {
            char *nb = realloc(buf, cap * 2);
            if (!nb) {
                free(buf);
                buf = NULL;
                break;
            }
            buf = nb;
            cap *= 2;
        }
    }
    if (buf) buf[len] = '\0';
    int status = pclose(p);
    if (output)
        *output = buf;
    else
        free(buf);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

double tlbf_test_rel_diff(const double *a, const double *b, size_t n, double scale)
{
    double num = 0, den = scale;
    for (size_t i = 0; i < n; ++i) {
        double d = fabs(a[i] - b[i]);
        if (d > num || isnan(d)) num = d;
        if (fabs(b[i]) > den) den = fabs(b[i]);
    }
    return den > 0 ? num / den : num;
}

void tlbf_test_assert_near(double actual, double expected, double tol, const char *a_text,
                           const char *e_text, const char *file, int line)
{
    double d = fabs(actual - expected);
    if (d <= tol) /* false for NaN */
        return;
    print_error("%s = %.17g\n%s = %.17g\n|difference| = %.3g > tolerance %.3g\n", a_text, actual,
                e_text, expected, d, tol);
    _fail(file, line);
}

void tlbf_test_assert_below(double actual, double limit, const char *a_text, const char *l_text,
                            const char *file, int line)
{
    if (actual < limit) /* false for NaN */
        return;
    print_error("%s = %.17g\nis not below\n%s = %.17g\n", a_text, actual, l_text, limit);
    _fail(file, line);
}

int tlbf_test_run_tlbf(const char *args, char **out, char **errout)
{
    char cmd[8192], errfile[4096];
    snprintf(errfile, sizeof errfile, "%s/stderr.txt", tlbf_test_tmpdir());
    /* a subshell: tlbf_test_run's own 2>&1 then applies to it, not to tlbf */
    snprintf(cmd, sizeof cmd, "('%s' %s 2>'%s')", tlbf_test_exe(), args, errfile);
    int rc = tlbf_test_run(cmd, out);
    if (errout) {
        FILE *f = fopen(errfile, "rb");
        *errout = NULL;
        if (f) {
            fseek(f, 0, SEEK_END);
            long n = ftell(f);
            fseek(f, 0, SEEK_SET);
            *errout = calloc((size_t)n + 1, 1);
            if (*errout && fread(*errout, 1, (size_t)n, f) != (size_t)n) (*errout)[0] = '\0';
            fclose(f);
        }
    }
    return rc;
}
