/* tlbf_model.h - the model description: plain data filled by the readers
 * (native JSON, OpenSim .osim), validated, and compiled into a Simbody system
 * by tlbf_dynamics.h. Nothing here knows Simbody.
 *
 * Ownership: a tlbf_model_desc owns every string and array it points to;
 * tlbf_model_desc_free releases them. Indices are 0-based. Body 0 is always
 * the ground ("ground", mass 0, no joint). Units SI, angles in radians. */
#ifndef TLBF_MODEL_H
#define TLBF_MODEL_H

#include "tlbf_base.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Location of a description element in its source file, for messages. */
typedef struct tlbf_source_loc {
    int line; /* 0 when unknown (JSON values carry no line numbers) */
} tlbf_source_loc;

/* A frame offset: translation, then OpenSim body-fixed X-Y-Z rotation. */
typedef struct tlbf_frame_desc {
    double translation[3];
    double rotation_xyz[3];
} tlbf_frame_desc;

typedef struct tlbf_mesh_desc {
    char *file; /* as written in the model (bare name or path) */
    double scale[3];
    int frame_body;         /* body the mesh is attached to */
    tlbf_frame_desc offset; /* mesh frame in the body frame */
} tlbf_mesh_desc;

typedef struct tlbf_body_desc {
    char *name;
    double mass;
    double mass_center[3];
    double inertia[6]; /* about the mass centre, body axes: Ixx Iyy Izz Ixy Ixz Iyz */
    tlbf_source_loc loc;
} tlbf_body_desc;

typedef enum tlbf_joint_type {
    TLBF_JOINT_WELD = 0,
    TLBF_JOINT_PIN,       /* rotation about the joint frame's z axis (OpenSim, Simbody) */
    TLBF_JOINT_UNIVERSAL, /* rotations about x then the new y */
    TLBF_JOINT_GIMBAL,    /* body-fixed x-y-z rotations */
    TLBF_JOINT_BALL,      /* 3 rotations (Euler angles in Simbody) */
    TLBF_JOINT_FREE,      /* 3 rotations, 3 translations */
    TLBF_JOINT_CUSTOM,    /* OpenSim CustomJoint: 6 function-driven axes */
    TLBF_JOINT_TYPE_COUNT
} tlbf_joint_type;

/* The native name of a joint type ("weld", "pin", "universal", "gimbal",
 * "ball", "free", "custom"; docs/model-format.md), NULL for no such type. */
const char *tlbf_joint_type_name(tlbf_joint_type t);
/* The joint type of that name, or -1. */
int tlbf_joint_type_from_name(const char *name);

/* One axis of a custom joint: the joint moves by function(coords) about
 * (axes 0..2, rotations) or along (axes 3..5, translations) `axis`, given in
 * the joint's parent frame. n_coords == 0 means a constant function. */
typedef struct tlbf_axis_desc {
    double axis[3];
    int n_coords;
    int coords[6];          /* model coordinate indices, the function's arguments */
    tlbf_function function; /* n_args == n_coords */
} tlbf_axis_desc;

typedef struct tlbf_joint_desc {
    char *name;
    tlbf_joint_type type;
    int parent;                /* body index */
    int child;                 /* body index; each non-ground body is the child of one joint */
    tlbf_frame_desc in_parent; /* joint frame in the parent body */
    tlbf_frame_desc in_child;  /* joint frame in the child body */
    int n_coords;  /* mobilities: WELD 0, PIN 1, UNIVERSAL 2, GIMBAL/BALL 3, FREE 6, CUSTOM k */
    int coords[6]; /* model coordinate indices in mobility order */
    tlbf_axis_desc axes[6]; /* CUSTOM only: x/y/z rotation slots then translations,
                               in the order OpenSim's SpatialTransform lists them */
    tlbf_source_loc loc;
} tlbf_joint_desc;

typedef enum tlbf_motion_type {
    TLBF_MOTION_ROTATIONAL = 0,
    TLBF_MOTION_TRANSLATIONAL,
    TLBF_MOTION_COUPLED
} tlbf_motion_type;

typedef struct tlbf_coordinate_desc {
    char *name;
    int joint; /* owning joint index */
    tlbf_motion_type motion;
    double range[2]; /* [min, max] */
    double default_value;
    double default_speed;
    int locked;  /* held at default_value: compiled out of the dynamics */
    int clamped; /* range enforced */
    tlbf_source_loc loc;
} tlbf_coordinate_desc;

/* q[dependent] = function(q[independent[0..n)]) (OpenSim CoordinateCouplerConstraint,
 * scale factor folded into function.scale). */
typedef struct tlbf_coupling_desc {
    char *name;
    int dependent;
    int n_independent;
    int independent[6];
    tlbf_function function;
    int active;
    tlbf_source_loc loc;
} tlbf_coupling_desc;

/* ------------------------------------------------------ muscles and paths */

typedef enum tlbf_path_point_type {
    TLBF_POINT_FIXED = 0,
    TLBF_POINT_CONDITIONAL, /* active while coordinate is inside range */
    TLBF_POINT_MOVING       /* location[k] = function_k(coordinate_k) */
} tlbf_path_point_type;

typedef struct tlbf_path_point_desc {
    char *name;
    tlbf_path_point_type type;
    int body;
    double location[3];       /* FIXED, CONDITIONAL */
    int coordinate;           /* CONDITIONAL */
    double range[2];          /* CONDITIONAL */
    int moving_coordinate[3]; /* MOVING: x, y, z; -1 = constant */
    tlbf_function moving_function[3];
    tlbf_source_loc loc;
} tlbf_path_point_desc;

/* tlbf_wrap_type is in tlbf_base.h (both path engines use it). */
typedef struct tlbf_wrap_object_desc {
    char *name;
    tlbf_wrap_type type;
    int body;
    tlbf_frame_desc frame;             /* translation and xyz_body_rotation */
    double radius;                     /* sphere, cylinder */
    double length;                     /* cylinder */
    double radii[3];                   /* ellipsoid semi-axes */
    double inner_radius, outer_radius; /* torus */
    char quadrant[4];                  /* "all", "x", "-x", "y", "-y", "z", "-z" */
    int active;
    tlbf_source_loc loc;
} tlbf_wrap_object_desc;

typedef struct tlbf_path_wrap_desc {
    int wrap_object; /* index into wrap_objects */
    char *method;    /* "hybrid", "midpoint", "axial" or "" (default) */
    int range[2];    /* path point range (1-based as OpenSim), -1 -1 = all */
    tlbf_source_loc loc; /* the <PathWrap> */
} tlbf_path_wrap_desc;

typedef struct tlbf_param {
    char *name;
    double value;
} tlbf_param;

typedef struct tlbf_muscle_desc {
    char *name;
    char *class_name; /* "Thelen2003Muscle", "Schutte1993Muscle", "PathActuator", ... */
    double max_isometric_force;
    double optimal_fiber_length;
    double tendon_slack_length;
    double pennation_angle;
    double max_contraction_velocity;
    int n_params; /* further numeric parameters, by OpenSim name */
    tlbf_param *params;
    int n_points;
    tlbf_path_point_desc *points;
    int n_wraps;
    tlbf_path_wrap_desc *wraps;
    tlbf_source_loc loc;
    /* Curves the file gives (1.9-era <active_force_length_curve> splines,
     * native "curves"); has_* == 0: the muscle model builds its own from its
     * parameters (OpenSim 4's curve objects carry parameters, which are in
     * params as "ActiveForceLengthCurve.min_norm_active_fiber_length", ...).
     * Arguments: normalized fibre length (active, passive), tendon strain
     * (tendon), normalized fibre velocity (force-velocity); docs/muscles.md. */
    int has_active_force_length;
    tlbf_function active_force_length;
    int has_passive_force_length;
    tlbf_function passive_force_length;
    int has_tendon_force_length;
    tlbf_function tendon_force_length;
    int has_force_velocity;
    tlbf_function force_velocity;
} tlbf_muscle_desc;

/* The four curves of a muscle by index (0 active_force_length, 1
 * passive_force_length, 2 tendon_force_length, 3 force_velocity), for code
 * that treats them alike; the names are the native JSON keys. */
enum { TLBF_MUSCLE_CURVE_COUNT = 4 };
const char *tlbf_muscle_curve_name(int k);
tlbf_function *tlbf_muscle_curve(tlbf_muscle_desc *m, int k, int **has);
const tlbf_function *tlbf_muscle_curve_const(const tlbf_muscle_desc *m, int k, int *has);

/* ----------------------------------------------------------- the model */

typedef struct tlbf_model_desc {
    char *name;
    char *source; /* file it was read from ("" if built in memory) */
    double gravity[3];
    int n_metadata; /* free-form key/value strings (credits, sources) */
    char **metadata_keys;
    char **metadata_values;
    int n_bodies;
    tlbf_body_desc *bodies; /* bodies[0] is ground */
    int n_joints;
    tlbf_joint_desc *joints;
    int n_coords;
    tlbf_coordinate_desc *coords;
    int n_couplings;
    tlbf_coupling_desc *couplings;
    int n_muscles;
    tlbf_muscle_desc *muscles;
    int n_wrap_objects;
    tlbf_wrap_object_desc *wrap_objects;
    int n_meshes;
    tlbf_mesh_desc *meshes;
} tlbf_model_desc;

/* An empty model holding only the ground body. */
int tlbf_model_desc_init(tlbf_model_desc *d, const char *name, tlbf_error *err);
void tlbf_model_desc_free(tlbf_model_desc *d);
int tlbf_model_desc_copy(tlbf_model_desc *dst, const tlbf_model_desc *src, tlbf_error *err);

/* 1 if a and b describe the same model (every field, numbers bit-for-bit).
 * Provenance is not part of the model: `source` and the elements' `loc` are
 * not compared, nor fields an element's type does not use (axes of
 * non-custom joints, a fixed point's moving functions, a sphere's length). */
int tlbf_model_desc_equal(const tlbf_model_desc *a, const tlbf_model_desc *b);

/* Lookups by name; -1 when absent. */
int tlbf_model_find_body(const tlbf_model_desc *d, const char *name);
int tlbf_model_find_joint(const tlbf_model_desc *d, const char *name);
int tlbf_model_find_coordinate(const tlbf_model_desc *d, const char *name);
int tlbf_model_find_muscle(const tlbf_model_desc *d, const char *name);

/* Check everything the compiler relies on: tree topology (one parent, no
 * cycle, reachable from ground), unique names, positive masses and physical
 * inertias (principal moments >= 0 obeying the triangle inequality), finite
 * numbers, valid indices, functions prepared. Messages name the source file,
 * the element and, where known, the line. */
int tlbf_model_desc_validate(const tlbf_model_desc *d, tlbf_error *err);

/* Is an inertia (about the mass centre: Ixx Iyy Izz Ixy Ixz Iyz) physical?
 * Fills the principal moments (ascending) and returns 0 when they are
 * non-negative and obey the triangle inequality (relative tolerance 1e-9),
 * 1 for a negative moment, 2 for a triangle violation, TLBF_ENUMERIC when
 * the eigenvalue computation fails. */
int tlbf_inertia_check(const double inertia[6], double principal[3]);

/* Flags of tlbf_model_desc_validate_ex. */
enum {
    /* Kinematic use only (paths, moment arms, kinematics): allow moving
     * bodies of zero mass, as the Holzbaur 2005 file has. Negative masses
     * and non-physical inertias are still errors. */
    TLBF_VALIDATE_KINEMATIC = 1
};
int tlbf_model_desc_validate_ex(const tlbf_model_desc *d, int flags, tlbf_error *err);

/* More lookups by name; -1 when absent. */
int tlbf_model_find_coupling(const tlbf_model_desc *d, const char *name);
int tlbf_model_find_wrap_object(const tlbf_model_desc *d, const char *name);

/* Builders: append one zeroed element with a copy of `name` and return its
 * index (or a negative TLBF_E* code). add_coordinate also appends the new
 * coordinate to joint `joint`'s coords[] and sets a default range ([-pi, pi]
 * rad, or [-1, 1] m for translations). New couplings are active; new wrap
 * objects active with quadrant "all"; new path points have coordinate and
 * moving_coordinate[] = -1; new meshes scale 1. */
int tlbf_model_add_body(tlbf_model_desc *d, const char *name, tlbf_error *err);
int tlbf_model_add_joint(tlbf_model_desc *d, const char *name, tlbf_joint_type type, int parent,
                         int child, tlbf_error *err);
int tlbf_model_add_coordinate(tlbf_model_desc *d, const char *name, int joint,
                              tlbf_motion_type motion, tlbf_error *err);
int tlbf_model_add_coupling(tlbf_model_desc *d, const char *name, tlbf_error *err);
int tlbf_model_add_muscle(tlbf_model_desc *d, const char *name, const char *class_name,
                          tlbf_error *err);
int tlbf_model_add_wrap_object(tlbf_model_desc *d, const char *name, tlbf_wrap_type type, int body,
                               tlbf_error *err);
int tlbf_model_add_mesh(tlbf_model_desc *d, const char *file, int body, tlbf_error *err);
int tlbf_model_add_metadata(tlbf_model_desc *d, const char *key, const char *value,
                            tlbf_error *err);
int tlbf_muscle_add_point(tlbf_muscle_desc *m, const char *name, tlbf_path_point_type type,
                          int body, tlbf_error *err);
int tlbf_muscle_add_param(tlbf_muscle_desc *m, const char *name, double value, tlbf_error *err);
int tlbf_muscle_add_wrap(tlbf_muscle_desc *m, int wrap_object, const char *method, int range_first,
                         int range_last, tlbf_error *err);

/* The range a coordinate gets when none is given: [-pi, pi] rad, or
 * [-1, 1] m for translations (add_coordinate's default). */
void tlbf_coordinate_default_range(tlbf_motion_type motion, double range[2]);

/* Number of independent degrees of freedom: unlocked coordinates minus
 * active couplings whose dependent coordinate is unlocked. */
int tlbf_model_dof(const tlbf_model_desc *d);
int tlbf_model_unlocked_coordinates(const tlbf_model_desc *d);

/* ------------------------------------------- muscles and wrap surfaces */

/* The muscle classes tlbf models ("Thelen2003Muscle, Schutte1993Muscle,
 * ..."), as one string for messages; 1 if class_name is one of them. */
const char *tlbf_muscle_classes_supported(void);
int tlbf_muscle_class_is_modelled(const char *class_name);

/* The method of that name ("" and "hybrid" are OpenSim's default; case
 * matters: the readers lower-case), or -1. */
int tlbf_wrap_method_from_name(const char *name);
/* The quadrant string of a wrap object ("all", "x", "-x", ...) as the
 * engines take it: axis -1 for all, else 0..2 with sign +1 or -1. Returns
 * 0, or -1 for a string that is not a quadrant. */
int tlbf_wrap_quadrant_parse(const char *quadrant, int *axis, int *sign);

/* 1 (with the reason in why) when a wrap object's sizes are unusable: a
 * size not finite and positive, or a torus whose outer_radius does not
 * exceed its inner_radius (OpenSim's WrapTorus rule); 0 when fine. */
int tlbf_wrap_object_size_fault(const tlbf_wrap_object_desc *w, char *why, size_t size);

/* Fill the engine's surface for wrap object `wrap_object`: type, sizes,
 * quadrant axis and sign, name (points into d: valid while d lives) and
 * method HYBRID (a path wrap may choose another: tlbf_path_wrap_surface).
 * The surface's frame S is the wrap object's frame (its translation and
 * xyz_body_rotation in its body); the pose is the caller's. An inactive
 * object is filled too (the caller skips it). Errors: index out of range
 * or a description that validation would refuse (sizes, quadrant). */
int tlbf_wrap_object_surface(const tlbf_model_desc *d, int wrap_object, tlbf_wrap_surface *out,
                             tlbf_error *err);
/* The same for the k-th path wrap of muscle `muscle`, with that wrap's
 * method, and (pw may be NULL) its engine layout entry: surface index =
 * the wrap object's index, OpenSim's 1-based range made 0-based. */
int tlbf_path_wrap_surface(const tlbf_model_desc *d, int muscle, int k, tlbf_wrap_surface *out,
                           tlbf_path_wrap *pw, tlbf_error *err);

/* ----------------------------------------------------------- native JSON */

/* Read a native model (docs/model-format.md). A file may hold several
 * variants ("variants": {...}); `variant` selects one (NULL = the file's
 * default_variant). Validates before returning. */
int tlbf_model_read_json(const char *path, const char *variant, tlbf_model_desc *d,
                         tlbf_error *err);
int tlbf_model_read_json_string(const char *text, const char *source_name, const char *variant,
                                tlbf_model_desc *d, tlbf_error *err);
/* Names of the variants of a native file (caller frees each and the array). */
int tlbf_model_json_variants(const char *path, char ***names, int *count, tlbf_error *err);

int tlbf_model_write_json(const tlbf_model_desc *d, const char *path, tlbf_error *err);
/* Returns a malloc'd string (caller frees). */
int tlbf_model_write_json_string(const tlbf_model_desc *d, char **text, tlbf_error *err);

/* --------------------------------------------------------- OpenSim .osim */

typedef struct tlbf_osim_options {
    int strict; /* unsupported elements are errors, not notes */
} tlbf_osim_options;

int tlbf_model_read_osim(const char *path, const tlbf_osim_options *opt, tlbf_model_desc *d,
                         tlbf_notes *notes, tlbf_error *err);
int tlbf_model_read_osim_memory(const char *buf, size_t len, const char *source_name,
                                const tlbf_osim_options *opt, tlbf_model_desc *d, tlbf_notes *notes,
                                tlbf_error *err);

/* ------------------------------------------------- OpenSim tool setup files */

/* What tlbf takes from an OpenSim tool's setup file (docs/opensim-import.md,
 * "Setup files"): an AnalyzeTool (its StaticOptimization analysis), a ForwardTool
 * or an InverseDynamicsTool. File names are resolved against the setup file's
 * folder, as OpenSim resolves them; what the file does not give is NaN, -1 or "". */
typedef enum tlbf_setup_tool {
    TLBF_SETUP_ANALYZE,
    TLBF_SETUP_FORWARD,
    TLBF_SETUP_INVERSE_DYNAMICS
} tlbf_setup_tool;

typedef struct tlbf_setup_file {
    char path[1024];     /* resolved; "" when absent or empty */
    char element[48];    /* the element it came from, for messages */
    int line;            /* of that element in the setup file (0: absent) */
} tlbf_setup_file;

#define TLBF_SETUP_MAX_FORCE_SETS 8

typedef struct tlbf_setup {
    tlbf_setup_tool tool;
    char tool_element[32]; /* "AnalyzeTool", ... */
    int version;           /* <OpenSimDocument Version>, 0 when absent */
    tlbf_setup_file model, coordinates, states, controls, external_loads, results_directory;
    tlbf_setup_file force_sets[TLBF_SETUP_MAX_FORCE_SETS];
    int n_force_sets;
    int replace_force_set;       /* -1: absent */
    double initial_time, final_time; /* the tool's range (InverseDynamicsTool: time_range) */
    double lowpass_hz;           /* lowpass_cutoff_frequency_for_coordinates; <= 0: none */
    double integrator_tolerance; /* integrator_error_tolerance */
    int solve_for_equilibrium;   /* solve_for_equilibrium_for_auxiliary_states; -1: absent */
    /* the AnalyzeTool's first StaticOptimization analysis that is on */
    int has_static_optimization;
    double activation_exponent;
    int use_muscle_physiology, use_model_force_set; /* -1: absent */
    double so_start_time, so_end_time;
} tlbf_setup;

/* Read a setup file. Errors name the file as given, the line and the element:
 * malformed XML, a tool tlbf does not run, a value that is not a number or not
 * true/false, more than TLBF_SETUP_MAX_FORCE_SETS force set files. Whether the
 * named files exist is for the caller to judge (a command line may replace them). */
int tlbf_setup_read(const char *path, tlbf_setup *s, tlbf_error *err);
/* The same from memory; file names resolve against source_name's folder. */
int tlbf_setup_read_memory(const char *buf, size_t len, const char *source_name, tlbf_setup *s,
                           tlbf_error *err);

/* Any model by extension: .osim, otherwise native JSON. Either way the
 * description is validated with TLBF_VALIDATE_KINEMATIC before returning
 * (zero-mass moving bodies are left for the system compiler to judge). */
int tlbf_model_read(const char *path, const char *variant, const tlbf_osim_options *opt,
                    tlbf_model_desc *d, tlbf_notes *notes, tlbf_error *err);

#ifdef __cplusplus
}
#endif
#endif
