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

/* ------------------------------------------- muscle path geometry (shared) */

/* What both path engines take and give: the analytic engine in muscles/
 * (tlbf_muscle.h) and Simbody's CablePath behind the bridge (tlbf_simbody.h).
 * Both are pure geometry in the ground frame: core/dynamics evaluates the
 * active path points and the wrap surfaces' poses at a configuration, calls
 * an engine, and maps the forces a unit tension exerts back to generalized
 * coordinates with the point and body Jacobians:
 *     -dl/dq = sum_points J_P^T point_force + sum_wraps J_S^T wrap_force,
 * J_S being the 6 x n frame Jacobian (angular rows first) of the surface's
 * body at the surface origin. Kinematic-only bodies and moving points are
 * the caller's business (their ground positions and Jacobians); an engine
 * never sees a body or a coordinate. */

typedef enum tlbf_wrap_type {
    TLBF_WRAP_SPHERE = 0,
    TLBF_WRAP_CYLINDER,
    TLBF_WRAP_ELLIPSOID,
    TLBF_WRAP_TORUS
} tlbf_wrap_type;

/* OpenSim's PathWrap methods; the ellipsoid uses them, the others ignore. */
typedef enum tlbf_wrap_method {
    TLBF_WRAP_METHOD_HYBRID = 0, /* OpenSim's default ("" or "hybrid") */
    TLBF_WRAP_METHOD_MIDPOINT,
    TLBF_WRAP_METHOD_AXIAL
} tlbf_wrap_method;

/* A rigid transform x_G = R x_S + p; R column-major (R[i + 3*j]), as
 * tlbf_sb_transform and tlbf_rotation_from_xyz. */
typedef struct tlbf_pose {
    double R[9];
    double p[3];
} tlbf_pose;

/* A wrap surface in its own frame S (OpenSim's conventions: a cylinder's
 * axis and a torus's symmetry axis are S's z axis). Immutable. */
typedef struct tlbf_wrap_surface {
    const char *name;                  /* for messages */
    tlbf_wrap_type type;
    double radius;                     /* sphere, cylinder */
    double length;                     /* cylinder */
    double radii[3];                   /* ellipsoid semi-axes */
    double inner_radius, outer_radius; /* torus, as OpenSim's WrapTorus */
    int quadrant_axis;                 /* -1 = all, else 0 x, 1 y, 2 z */
    int quadrant_sign;                 /* +1 or -1 (with quadrant_axis >= 0) */
    tlbf_wrap_method method;
} tlbf_wrap_surface;

/* One wrap of a path: a surface and OpenSim's point range. */
typedef struct tlbf_path_wrap {
    int surface;     /* index into the caller's surface array */
    int first_point; /* OpenSim's range, 0-based over the listed points, */
    int last_point;  /* inclusive; -1 -1 = the whole path */
} tlbf_path_wrap;

/* A path's fixed layout: how many points are listed (fixed, conditional
 * and moving alike) and its wraps in the order OpenSim applies them. */
typedef struct tlbf_path_layout {
    const char *name; /* the muscle, for messages */
    int n_points;
    int n_wraps;
    const tlbf_path_wrap *wraps;
} tlbf_path_layout;

/* One configuration of a path, all in ground. */
typedef struct tlbf_path_input {
    int n_active;               /* active points (>= 2), in path order */
    const int *active;          /* listed index of each active point */
    const double *points;       /* 3 per active point */
    const tlbf_pose *wrap_pose; /* per layout wrap: its surface frame S */
} tlbf_path_input;

/* What an engine returns. Arrays are the caller's, sized by the layout:
 * point_force 3 * n_points (entries of active points filled, in active
 * order), wrap_force 6 * n_wraps, wrap_contact n_wraps; polyline may be
 * NULL, else max_polyline points of 3 (the path as drawn: points, tangent
 * points and samples of the arcs on the surfaces). */
typedef struct tlbf_path_solution {
    double length;
    double *point_force; /* force a unit tension exerts on each active point */
    double *wrap_force;  /* per wrap: moment about the surface origin, then force */
    int *wrap_contact;   /* per wrap: 1 while the path touches the surface */
    double *polyline;
    int max_polyline;
    int n_polyline;
} tlbf_path_solution;

#ifdef __cplusplus
}
#endif
#endif
