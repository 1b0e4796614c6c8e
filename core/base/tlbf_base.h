/* tlbf_base.h - the one header every tlbf module includes.
 *
 * Error type and codes, and the scalar function type shared by the model
 * description (core) and the Simbody bridge: both evaluate the same OpenSim
 * functions (joint axes, couplings), so one evaluator serves both instead of
 * two spline implementations that could drift apart.
 *
 * Conventions: every fallible call returns 0 (TLBF_OK) or a negative TLBF_E*
 * code and fills a caller-supplied tlbf_error (which may be NULL). Libraries
 * never print, exit or abort. Matrices are column-major. */
#ifndef TLBF_BASE_H
#define TLBF_BASE_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------- errors */

enum {
    TLBF_OK = 0,
    TLBF_EINVAL = -1,       /* bad argument or bad input data */
    TLBF_ENOMEM = -2,       /* allocation failed */
    TLBF_EIO = -3,          /* file could not be read or written */
    TLBF_EPARSE = -4,       /* malformed file (syntax) */
    TLBF_EUNSUPPORTED = -5, /* valid input that tlbf does not support */
    TLBF_ENUMERIC = -6,     /* NaN, Inf, singular or non-physical numbers */
    TLBF_ESIMBODY = -7,     /* Simbody raised an exception */
    TLBF_EINFEASIBLE = -8,  /* optimization problem has no feasible point */
    TLBF_EMAXITER = -9,     /* iteration limit reached */
    TLBF_ERANK = -10,       /* rank-deficient Jacobian or constraint set */
    TLBF_EDIVERGED = -11,   /* simulation or iteration diverged */
    TLBF_ETOLERANCE = -12   /* a checked figure exceeded its tolerance */
};

#define TLBF_ERROR_MESSAGE_SIZE 1024

typedef struct tlbf_error {
    int code;
    char message[TLBF_ERROR_MESSAGE_SIZE];
} tlbf_error;

/* Fill err (if not NULL) with code and a printf-style message; returns code. */
int tlbf_error_set(tlbf_error *err, int code, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* Prefix an existing message ("file.json: " + old message); returns err->code. */
int tlbf_error_prefix(tlbf_error *err, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

void tlbf_error_clear(tlbf_error *err);

/* Short name of an error code ("invalid input", "parse error", ...). */
const char *tlbf_strerror(int code);

/* ------------------------------------------------------------- functions */

/* Scalar functions of joint coordinates, as OpenSim defines them. */
typedef enum tlbf_function_type {
    TLBF_FN_CONSTANT = 0,         /* c[0]; n_args 0 (or any: ignored) */
    TLBF_FN_LINEAR,               /* sum_k c[k] x[k] + c[n_args]; n = n_args + 1 */
    TLBF_FN_NATURAL_CUBIC_SPLINE, /* knots x[0..n), y[0..n); n_args 1 */
    TLBF_FN_SIMM_SPLINE,          /* OpenSim SimmSpline (FMM end conditions); n_args 1 */
    TLBF_FN_PIECEWISE_LINEAR,     /* knots x, y; linear extrapolation; n_args 1 */
    TLBF_FN_POLYNOMIAL            /* sum_k c[k] x^k, ascending powers; n_args 1 */
} tlbf_function_type;

typedef struct tlbf_function {
    tlbf_function_type type;
    int n_args;   /* number of arguments (coordinates) the function takes */
    int n;        /* number of knots (splines) or coefficients (others) */
    double *x;    /* knots, strictly increasing (splines, piecewise linear) */
    double *y;    /* knot values */
    double *c;    /* coefficients (constant, linear, polynomial) */
    double scale; /* output multiplier (OpenSim MultiplierFunction); 1 by default */
    double *work; /* derived spline coefficients, owned; filled by tlbf_function_prepare */
} tlbf_function;

/* Validate f (finite numbers, increasing knots, sizes) and precompute spline
 * coefficients. Must be called before evaluation. */
int tlbf_function_prepare(tlbf_function *f, tlbf_error *err);

/* f(x); x has n_args entries. */
double tlbf_function_value(const tlbf_function *f, const double *x);

/* Partial derivative of order `order` (1..3) with respect to the arguments
 * listed in components[0..order) (Simbody's Function::calcDerivative). */
double tlbf_function_derivative(const tlbf_function *f, const double *x, int order,
                                const int *components);

/* Deep copy (dst must not own memory); dst is prepared when src was. */
int tlbf_function_copy(tlbf_function *dst, const tlbf_function *src, tlbf_error *err);

/* Release the arrays of f (not f itself) and zero it. */
void tlbf_function_free(tlbf_function *f);

/* Structural equality (type, sizes, numbers bit-for-bit, scale). */
int tlbf_function_equal(const tlbf_function *a, const tlbf_function *b);

/* Convenience constructors (dst must not own memory). */
int tlbf_function_make_constant(tlbf_function *dst, double value, tlbf_error *err);
int tlbf_function_make_linear(tlbf_function *dst, int n_args, const double *slopes,
                              double intercept, tlbf_error *err);

/* ------------------------------------------------------------- notes */

/* Notes a library collects instead of printing ("file:line: element ...
 * ignored", "a unit was assumed because ..."); the CLI prints them. */
typedef struct tlbf_notes {
    int count;
    char **lines;
} tlbf_notes;

/* Append a printf-style note. Returns TLBF_OK or TLBF_ENOMEM (and then the
 * note is lost, which the caller must report: no note is dropped silently).
 * notes may be NULL (the note is discarded by request, TLBF_OK). */
int tlbf_notes_add(tlbf_notes *notes, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
void tlbf_notes_free(tlbf_notes *n);

/* ------------------------------------------------------- small helpers */

/* malloc'd copy of s (NULL for NULL or on allocation failure). */
char *tlbf_strdup(const char *s);

/* Grow *array of elem_size-byte elements so that it holds at least `need`
 * elements; capacity doubles. New elements are zeroed. Returns TLBF_OK or
 * TLBF_ENOMEM (the array is then unchanged). */
int tlbf_array_reserve(void **array, int *capacity, int need, size_t elem_size);

/* C = A B for column-major 3x3 matrices (C may alias A or B). */
void tlbf_mat3_mul(const double A[9], const double B[9], double C[9]);

/* TLBF_OK when `path` can be opened for reading as a file; otherwise
 * TLBF_EIO with "<path>: is a directory, not a <what>" or "<path>: cannot
 * open: <the errno text>" (what: "model file", "problem file", ...). */
int tlbf_check_input_file(const char *path, const char *what, tlbf_error *err);

/* 1 when a and b name the same existing file (same device and inode, so
 * "m.json" and "./dir/../m.json" or a hard link agree), 0 otherwise
 * (different files, or either does not exist). */
int tlbf_same_file(const char *a, const char *b);

/* 1 if every entry of v[0..n) is finite. */
int tlbf_all_finite(const double *v, size_t n);

/* The shortest of %.15g, %.16g, %.17g that strtod maps back to v exactly,
 * so written numbers read like hand-written ones and still round-trip
 * (0.03 stays "0.03", not "0.029999999999999999"). size >= 32. */
void tlbf_format_double(double v, char *buf, size_t size);

/* Rotation matrix (column-major 3x3) from OpenSim body-fixed X-Y-Z angles. */
void tlbf_rotation_from_xyz(const double angles[3], double R[9]);

#ifdef __cplusplus
}
#endif
#endif
