/* tlbf_base.c - error handling and small helpers shared by every module. */
#include "tlbf_base.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
    if (!err)
        return TLBF_EINVAL;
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
    if (np > sizeof err->message - 1)
        np = sizeof err->message - 1;
    if (no > sizeof err->message - 1 - np)
        no = sizeof err->message - 1 - np;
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
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

void tlbf_format_double(double v, char *buf, size_t size)
{
    for (int prec = 15; prec <= 17; ++prec) {
        snprintf(buf, size, "%.*g", prec, v);
        if (strtod(buf, NULL) == v)
            break;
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
