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

const char *tlbf_test_data(const char *relative)
{
    const char *root = getenv("TLBF_REFERENCE_DATA");
    if (!root || !*root)
        root = TLBF_SOURCE_DIR "/../shared/data";
    const char *p = stash(root, relative);
    struct stat st;
    return stat(p, &st) == 0 ? p : NULL;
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

const char *tlbf_test_tmpdir(void)
{
    static char dir[4096];
    if (!dir[0]) {
        const char *base = getenv("TMPDIR");
        snprintf(dir, sizeof dir, "%s/tlbf-test-XXXXXX", base && *base ? base : "/tmp");
        if (!mkdtemp(dir))
            snprintf(dir, sizeof dir, "/tmp");
    }
    return dir;
}

int tlbf_test_run(const char *command, char **output)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "%s 2>&1", command);
    FILE *p = popen(cmd, "r");
    if (!p)
        return -1;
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
    if (buf)
        buf[len] = '\0';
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
        if (d > num || isnan(d))
            num = d;
        if (fabs(b[i]) > den)
            den = fabs(b[i]);
    }
    return den > 0 ? num / den : num;
}

void tlbf_test_assert_near(double actual, double expected, double tol, const char *a_text,
                           const char *e_text, const char *file, int line)
{
    double d = fabs(actual - expected);
    if (d <= tol) /* false for NaN */
        return;
    print_error("%s = %.17g\n%s = %.17g\n|difference| = %.3g > tolerance %.3g\n", a_text,
                actual, e_text, expected, d, tol);
    _fail(file, line);
}
