/* muscle_internal.h - what the musculotendon files of muscles/ share: the
 * muscle record, its curves and the two scalar solvers (docs/muscles.md).
 * Private to muscles/. */
#ifndef TLBF_MUSCLE_INTERNAL_H
#define TLBF_MUSCLE_INTERNAL_H

#include "tlbf_muscle.h"

typedef enum muscle_kind {
    MUSCLE_THELEN = 0,
    MUSCLE_SCHUTTE,
    MUSCLE_MILLARD,
    MUSCLE_ZAJAC,
    MUSCLE_PATH_ACTUATOR
} muscle_kind;

/* A segmented quintic Bezier curve (OpenSim's SmoothSegmentedFunction):
 * n_seg segments of 6 control points each, linear extrapolation outside
 * [x0, x1] with the given end slopes. */
#define MUSCLE_BEZIER_MAX_SEGMENTS 5
typedef struct muscle_bezier {
    int n_seg;
    double px[MUSCLE_BEZIER_MAX_SEGMENTS][6];
    double py[MUSCLE_BEZIER_MAX_SEGMENTS][6];
    double x0, x1, y0, y1, dydx0, dydx1;
} muscle_bezier;

/* Which implementation a curve has: the model's closed form, a Bezier curve
 * (Millard), or a tlbf_function given through tlbf_muscle_input. */
typedef struct muscle_curve {
    int has_function;
    tlbf_function function; /* owned copy when has_function */
    int has_bezier;
    muscle_bezier bezier;
} muscle_curve;

struct tlbf_muscle {
    muscle_kind kind;
    char *name;
    char *class_name;
    char *where; /* "muscle 'X' (file:line)" for messages */
    double max_isometric_force;
    double optimal_fiber_length;
    double tendon_slack_length;
    double pennation_angle;
    double width;          /* l_opt sin(alpha_0): the fixed-width parallelogram's height */
    double velocity_scale; /* m/s of fibre velocity per unit normalised velocity */
    double damping;        /* beta of F_M = F0 (a f_L f_V + f_PE + beta v) */
    /* activation dynamics */
    double tau_act, tau_deact, min_activation;   /* Thelen, Millard, Zajac */
    double activation1, activation2, time_scale; /* Schutte */
    /* Thelen 2003 (and Zajac 1989, which shares the tendon and fv forms) */
    double tendon_strain_at_f0, muscle_strain_at_f0, kshape_active, kshape_passive;
    double af, flen, fv_threshold;
    double tendon_etoe, tendon_klin; /* derived, see muscle_curves.c */
    double active_width;             /* Zajac: half-width of the parabola */
    int activation_scales_velocity;  /* Thelen: Vmax (0.25 + 0.75 a) */
    muscle_curve active_fl, passive_fl, tendon_fl, force_velocity;
};

/* Curves (muscle_curves.c). Each returns the value and writes the
 * derivative. fv takes the activation used for Thelen's velocity scaling. */
double muscle_active_fl(const tlbf_muscle *m, double lN, double *dfl);
double muscle_passive_fl(const tlbf_muscle *m, double lN, double *dfpe);
double muscle_tendon_fl(const tlbf_muscle *m, double strain, double *dft);
double muscle_force_velocity(const tlbf_muscle *m, double vN, double a, double *dfv_dv,
                             double *dfv_da);
/* The normalised fibre velocity at which a f_L f_V(v) + beta v = target
 * (inverse force-velocity with damping). */
double muscle_fiber_velocity(const tlbf_muscle *m, double a, double fl, double target);

/* Bezier curves (muscle_bezier.c). */
double muscle_bezier_value(const muscle_bezier *b, double x, double *dydx);
void muscle_bezier_corner(muscle_bezier *b, int seg, double x0, double y0, double dydx0, double x1,
                          double y1, double dydx1, double curviness);
int muscle_millard_active_fl(muscle_bezier *b, double x0, double x1, double x3, double ylow,
                             double dydx);
int muscle_millard_fiber_fl(muscle_bezier *b, double e0, double e1, double klow, double kiso,
                            double curviness);
int muscle_millard_tendon_fl(muscle_bezier *b, double e0, double kiso, double ftoe,
                             double curviness);
int muscle_millard_force_velocity(muscle_bezier *b, double fmax_e, double dydx_c,
                                  double dydx_near_c, double dydx_iso, double dydx_e,
                                  double dydx_near_e, double conc_curviness, double ecc_curviness);

/* Bracketed Newton on an increasing scalar function (muscle_eval.c): the
 * bracket widens until the sign changes, never past limits; without a sign
 * change the end nearest to a root is returned with its residual. */
typedef double (*muscle_scalar_fn)(double x, double *dfdx, const void *ctx);
double muscle_solve_increasing(muscle_scalar_fn f, const void *ctx, const double bracket[2],
                               const double limits[2], double ftol, double xtol, double *residual);

#endif
