/* tlbf_base.c - error handling and small helpers shared by every module. */
#define _POSIX_C_SOURCE 200809L /* stat */
#include "tlbf_base.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

int tlbf_error_set(tlbf_error *err, int code, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        err->code = code;
        va_start(ap, fmt);
        vsnprintf(err->message, sizeof err->message, fmt, ap);
        va_end(ap);
    }
    return code;
}

int tlbf_error_prefix(tlbf_error *err, const char *fmt, ...)
{
    if (!err) return TLBF_EINVAL;
    char prefix[TLBF_ERROR_MESSAGE_SIZE];
    char old[TLBF_ERROR_MESSAGE_SIZE];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(prefix, sizeof prefix, fmt, ap);
    va_end(ap);
    memcpy(old, err->message, sizeof old);
    /* prefix + old message, truncated to the buffer (no format: GCC's
     * -Wformat-truncation would flag the deliberate truncation) */
    size_t np = strlen(prefix), no = strlen(old);
    if (np > sizeof err->message - 1) np = sizeof err->message - 1;
    if (no > sizeof err->message - 1 - np) no = sizeof err->message - 1 - np;
    memcpy(err->message, prefix, np);
    memcpy(err->message + np, old, no);
    err->message[np + no] = '\0';
    return err->code;
}

void tlbf_error_clear(tlbf_error *err)
{
    if (err) {
        err->code = TLBF_OK;
        err->message[0] = '\0';
    }
}

const char *tlbf_strerror(int code)
{
    switch (code) {
    case TLBF_OK: return "success";
    case TLBF_EINVAL: return "invalid input";
    case TLBF_ENOMEM: return "out of memory";
    case TLBF_EIO: return "input/output error";
    case TLBF_EPARSE: return "parse error";
    case TLBF_EUNSUPPORTED: return "unsupported";
    case TLBF_ENUMERIC: return "numerical error";
    case TLBF_ESIMBODY: return "Simbody error";
    case TLBF_EINFEASIBLE: return "infeasible";
    case TLBF_EMAXITER: return "iteration limit";
    case TLBF_ERANK: return "rank deficient";
    case TLBF_EDIVERGED: return "diverged";
    case TLBF_ETOLERANCE: return "tolerance exceeded";
    default: return "unknown error";
    }
}

int tlbf_all_finite(const double *v, size_t n)
{
    for (size_t i = 0; i < n; ++i)
        if (!isfinite(v[i])) return 0;
    return 1;
}

void tlbf_format_double(double v, char *buf, size_t size)
{
    for (int prec = 15; prec <= 17; ++prec) {
        snprintf(buf, size, "%.*g", prec, v);
        if (strtod(buf, NULL) == v) break;
    }
}

/* OpenSim's body-fixed X-Y-Z sequence: R = Rx(a) Ry(b) Rz(c). */
void tlbf_rotation_from_xyz(const double angles[3], double R[9])
{
    const double ca = cos(angles[0]), sa = sin(angles[0]);
    const double cb = cos(angles[1]), sb = sin(angles[1]);
    const double cc = cos(angles[2]), sc = sin(angles[2]);
    /* row-major entries r_ij of Rx*Ry*Rz, stored column-major R[i + 3j] */
    const double r[3][3] = {
        {cb * cc, -cb * sc, sb},
        {sa * sb * cc + ca * sc, -sa * sb * sc + ca * cc, -sa * cb},
        {-ca * sb * cc + sa * sc, ca * sb * sc + sa * cc, ca * cb},
    };
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            R[i + 3 * j] = r[i][j];
}

/* ------------------------------------------------------------- notes */

int tlbf_notes_add(tlbf_notes *notes, const char *fmt, ...)
{
    if (!notes) return TLBF_OK;
    va_list ap, ap2;
    va_start(ap, fmt);
    va_copy(ap2, ap);
    int len = vsnprintf(NULL, 0, fmt, ap);
    va_end(ap);
    if (len < 0) {
        va_end(ap2);
        return TLBF_EINVAL;
    }
    char *line = malloc((size_t)len + 1);
    char **lines = line ? realloc(notes->lines, (size_t)(notes->count + 1) * sizeof *lines) : NULL;
    if (!lines) {
        va_end(ap2);
        free(line);
        return TLBF_ENOMEM;
    }
    vsnprintf(line, (size_t)len + 1, fmt, ap2);
    va_end(ap2);
    notes->lines = lines;
    notes->lines[notes->count++] = line;
    return TLBF_OK;
}

void tlbf_notes_free(tlbf_notes *n)
{
    if (!n) return;
    for (int i = 0; i < n->count; ++i)
        free(n->lines[i]);
    free(n->lines);
    n->lines = NULL;
    n->count = 0;
}

/* ------------------------------------------------------- small helpers */

char *tlbf_strdup(const char *s)
{
    if (!s) return NULL;
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d) memcpy(d, s, n);
    return d;
}

int tlbf_array_reserve(void **array, int *capacity, int need, size_t elem_size)
{
    if (need <= *capacity) return TLBF_OK;
    int cap = *capacity > 0 ? *capacity : 4;
    while (cap < need)
        cap *= 2;
    void *p = realloc(*array, (size_t)cap * elem_size);
    if (!p) return TLBF_ENOMEM;
    memset((char *)p + (size_t)*capacity * elem_size, 0, (size_t)(cap - *capacity) * elem_size);
    *array = p;
    *capacity = cap;
    return TLBF_OK;
}

void tlbf_mat3_mul(const double A[9], const double B[9], double C[9])
{
    double T[9];
    for (int j = 0; j < 3; ++j)
        for (int i = 0; i < 3; ++i)
            T[i + 3 * j] = A[i] * B[3 * j] + A[i + 3] * B[1 + 3 * j] + A[i + 6] * B[2 + 3 * j];
    memcpy(C, T, sizeof T);
}

/* ------------------------------------------------------------- files */

int tlbf_check_input_file(const char *path, const char *what, tlbf_error *err)
{
    if (!path) return tlbf_error_set(err, TLBF_EINVAL, "NULL path");
    struct stat st;
    if (stat(path, &st) != 0)
        return tlbf_error_set(err, TLBF_EIO, "%s: cannot open: %s", path, strerror(errno));
    if (S_ISDIR(st.st_mode))
        return tlbf_error_set(err, TLBF_EIO, "%s: is a directory, not a %s", path,
                              what ? what : "file");
    FILE *f = fopen(path, "rb");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot open: %s", path, strerror(errno));
    fclose(f);
    return TLBF_OK;
}

int tlbf_same_file(const char *a, const char *b)
{
    struct stat sa, sb;
    if (!a || !b || stat(a, &sa) != 0 || stat(b, &sb) != 0) return 0;
    return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}
