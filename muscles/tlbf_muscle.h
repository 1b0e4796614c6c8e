/* tlbf_muscle.h - Hill-type musculotendon models and the analytic wrapping
 * engine. Pure C over tlbf_base.h; knows nothing of Simbody, of bodies or of
 * coordinates (docs/muscles.md, docs/paths.md).
 *
 * Two halves, each with its own prefix:
 *   tlbf_muscle_*  one musculotendon actuator: curves, rigid and elastic
 *                  tendon, activation dynamics (muscle_*.c);
 *   tlbf_wrap_*    the analytic path engine: a path's length and the forces
 *                  a unit tension exerts, from ground-frame points and
 *                  surface poses, with OpenSim's wrap semantics (wrap_*.c).
 * Libraries never print: errors come back as tlbf_error. */
#ifndef TLBF_MUSCLE_H
#define TLBF_MUSCLE_H

#include "tlbf_base.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ================================================= musculotendon models */

/* What a muscle is built from: the model description's fields, passed as
 * plain data (muscles/ does not see core/model). Parameters not named here
 * go by their OpenSim names in param_names/param_values
 * ("FmaxTendonStrain", "activation_time_constant", "damping", ...). A NULL
 * curve means the model's own (built from its parameters); a given curve
 * (Schutte 1993's splines from the file's <defaults>) replaces it. */
typedef struct tlbf_muscle_input {
    const char *name;       /* for messages */
    const char *class_name; /* OpenSim class: "Thelen2003Muscle", "Schutte1993Muscle",
                               "Millard2012EquilibriumMuscle", "Zajac1989",
                               "PathActuator", ... */
    const char *source_file; /* for messages ("" if none) */
    int source_line;         /* 0 if unknown */
    double max_isometric_force;
    double optimal_fiber_length;
    double tendon_slack_length;
    double pennation_angle; /* at optimal fibre length, rad */
    double max_contraction_velocity; /* optimal fibre lengths per second */
    int n_params;
    const char *const *param_names;
    const double *param_values;
    const tlbf_function *active_force_length;  /* normalized fibre length -> f_L */
    const tlbf_function *passive_force_length; /* normalized fibre length -> f_PE */
    const tlbf_function *tendon_force_length;  /* tendon strain -> normalized force */
    const tlbf_function *force_velocity;       /* normalized velocity -> f_V */
} tlbf_muscle_input;

typedef struct tlbf_muscle tlbf_muscle; /* immutable once created */

/* Validate the input (positive force and lengths, pennation in [0, pi/2),
 * finite numbers, a class this module models) and build the muscle. Errors
 * name source_file:source_line and the muscle. */
int tlbf_muscle_create(const tlbf_muscle_input *in, tlbf_muscle **m, tlbf_error *err);
void tlbf_muscle_free(tlbf_muscle *m);
const char *tlbf_muscle_name(const tlbf_muscle *m);

/* One evaluation of a muscle at musculotendon length lmt (m), lengthening
 * rate vmt (m/s) and activation a. Forces are along the tendon (N). */
typedef struct tlbf_muscle_eval {
    double force;           /* tendon force at activation a */
    double active_gain;     /* F_ii of MATH sec. 6: d force / d a at this state */
    double passive_force;   /* the force at a = 0 (f_pass of MATH sec. 6) */
    double isometric_force; /* at a = 1 and zero velocity (Fig. 9) */
    double fiber_length;    /* m */
    double fiber_velocity;  /* m/s */
    double pennation;       /* rad */
    double tendon_length;   /* m */
    double tendon_strain;   /* (l_T - l_TS) / l_TS */
    double residual;        /* elastic tendon: fibre-tendon equilibrium residual (N) */
} tlbf_muscle_eval;

/* Rigid tendon: the fibre follows lmt; force = active_gain * a +
 * passive_force exactly (Thelen's activation-scaled velocity taken at a = 1).
 * isometric_force is the active part at a = 1, zero velocity
 * (F0 f_L cos(alpha)). lmt <= tendon slack length is an error. */
int tlbf_muscle_eval_rigid(const tlbf_muscle *m, double lmt, double vmt, double a,
                           tlbf_muscle_eval *out, tlbf_error *err);

/* Elastic tendon, solved for fibre-tendon equilibrium at (lmt, vmt, a),
 * the tendon taken as not stretching at that instant; out->residual tells
 * how well it holds (large where no equilibrium exists: check it). */
int tlbf_muscle_eval_equilibrium(const tlbf_muscle *m, double lmt, double vmt, double a,
                                 tlbf_muscle_eval *out, tlbf_error *err);

/* Elastic tendon as a state: given the fibre length (the state), the fibre
 * velocity that holds equilibrium (the state's derivative) and the rest. At
 * a fixed fibre length the force does not depend on a: active_gain is 0 and
 * passive_force equals force. */
int tlbf_muscle_eval_state(const tlbf_muscle *m, double lmt, double vmt, double a,
                           double fiber_length, tlbf_muscle_eval *out, tlbf_error *err);

/* First-order activation dynamics: da/dt at excitation u and activation a. */
double tlbf_muscle_activation_rate(const tlbf_muscle *m, double excitation, double activation);

/* 1 if tlbf_muscle_create models this class name (OpenSim's names and the
 * aliases docs/muscles.md lists), else 0. */
int tlbf_muscle_class_supported(const char *class_name);

/* One line for `tlbf info`: the class and the parameters in use, defaults
 * included ("Thelen2003Muscle: max_isometric_force 624.3 N, ..."). Writes at
 * most size bytes (always terminated); returns the length it needed. */
int tlbf_muscle_describe(const tlbf_muscle *m, char *buf, size_t size);

/* ===================================================== analytic paths */

/* Limits of one path (the engine works on the stack, without allocation):
 * listed points, wraps, and the samples drawn on each wrapped arc. */
#define TLBF_WRAP_MAX_POINTS 64
#define TLBF_WRAP_MAX_WRAPS 8
#define TLBF_WRAP_ARC_SAMPLES 16
/* A polyline buffer (points of 3) that always suffices. */
#define TLBF_WRAP_POLYLINE_MAX(n_points, n_wraps)                                                  \
    ((n_points) + (n_wraps) * (2 + TLBF_WRAP_ARC_SAMPLES))

/* Solve one path (tlbf_path_layout/tlbf_path_input/tlbf_path_solution in
 * tlbf_base.h) over the given surfaces, with OpenSim's rules for which
 * segment a wrap takes, when it lifts off, quadrants and point ranges
 * (docs/paths.md). Sphere and cylinder are exact shortest paths (great
 * circle, helix). Ellipsoid and torus follow OpenSim's WrapEllipsoid (its
 * methods) and WrapTorus, whose paths are not shortest; their forces add
 * what the wrap plane's tilt and the torus cylinder's turn contribute, so
 * that point_force and wrap_force are -dl/dx of the returned length for
 * every surface. An end point inside a surface leaves that segment
 * straight, as in OpenSim. Bad input and a path that cannot be solved are
 * errors naming the path and the surface, never a number. No allocation;
 * reentrant. */
int tlbf_wrap_path_solve(const tlbf_wrap_surface *surfaces, const tlbf_path_layout *layout,
                         const tlbf_path_input *in, tlbf_path_solution *out, tlbf_error *err);

/* The same, drawing arc_samples (>= 0) points inside each wrapped arc instead
 * of TLBF_WRAP_ARC_SAMPLES: pictures want arcs whose polyline length matches
 * the path length (docs/views.md). The polyline then needs
 * TLBF_WRAP_POLYLINE_DRAWN points. */
#define TLBF_WRAP_POLYLINE_DRAWN(n_points, n_wraps, arc_samples)                                  \
    ((n_points) + (n_wraps) * (2 + (arc_samples)))
int tlbf_wrap_path_solve_drawn(const tlbf_wrap_surface *surfaces, const tlbf_path_layout *layout,
                               const tlbf_path_input *in, tlbf_path_solution *out,
                               int arc_samples, tlbf_error *err);

#ifdef __cplusplus
}
#endif
#endif
