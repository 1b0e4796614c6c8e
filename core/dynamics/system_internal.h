/* system_internal.h - private to core/dynamics: the layout of a compiled
 * system and of a state, shared by system.c (accessors, states, integration),
 * system_build.c (compilation), system_query.c (queries) and
 * system_geometry.c (rigid-transform helpers), and the muscle set of
 * muscle_*.c. docs/system.md describes the compilation, docs/paths.md the
 * muscle set. */
#ifndef TLBF_SYSTEM_INTERNAL_H
#define TLBF_SYSTEM_INTERNAL_H

#include "tlbf_dynamics.h"

/* Below this mass a body counts as massless (kinematic-only or an error):
 * MoBL's phantom bodies of 1e-4 kg stay dynamic. */
#define TLBF_SYS_MASSLESS_KG 1e-12

/* Nested kinematic-only bodies one Jacobian query walks through: muscle-point
 * bodies hang off a skeletal body, one or a few deep, so 64 is far beyond a
 * real model and lets the per-query frames live on the stack (no allocation
 * per query). */
#define TLBF_SYS_MAX_KINEMATIC_CHAIN 64

enum { COORD_SYSTEM = 0, COORD_LOCKED = 1, COORD_KINEMATIC = 2 };

struct tlbf_system {
    tlbf_model_desc desc;
    tlbf_sb_model *sb;
    int n, nc;
    int *sys_to_desc;    /* n */
    int *desc_to_sys;    /* desc.n_coords, -1 when not a system coordinate */
    int *sys_to_sb;      /* n: bridge q (= u) index of system coordinate i */
    int *coord_kind;     /* desc.n_coords: COORD_* */
    int *body_to_sb;     /* desc.n_bodies: bridge body index, -1 kinematic-only */
    int *body_joint;     /* desc.n_bodies: joint whose child it is, -1 ground */
    int *coupling_of;    /* desc.n_coords: coupling whose dependent it is, -1 */
    int *assemble_order; /* couplings (active, unlocked dependent) in dependency order */
    int n_assemble;
    int *row_coupling; /* nc: description coupling of each constraint row */
    int n_kinematic;   /* kinematic-only bodies */
    int conservative;
    tlbf_notes notes;
};

/* Bridge-ordered scratch of a state: one block, sliced once at allocation
 * (tlbf_sys_state_alloc) so no query computes offsets by hand. */
typedef struct tlbf_state_scratch {
    double *vec_a;  /* n: q, tau or udot in bridge order (a query's input) */
    double *vec_b;  /* n: u, udot or tau in bridge order (a query's output) */
    double *matrix; /* max(n, nc, 6) x n: M, Phi or a 6-row Jacobian in bridge order */
} tlbf_state_scratch;

struct tlbf_state {
    tlbf_sb_state *sb;
    int owns_sb;
    double *qd, *ud; /* description-sized scratch (all coordinates) */
    double *block;   /* the allocation behind `scratch` */
    tlbf_state_scratch scratch;
    double *v;  /* system-ordered scratch: n */
    double *D;  /* n_coords x n: d q_desc / d q_sys (kinematic Jacobians) */
    double *J6; /* 6 x n */
};

/* ---------------------------------------------- system_geometry.c */

/* File name for messages: the description's source, else its name. */
const char *tlbf_sys_source_name(const tlbf_model_desc *d);
void tlbf_sys_mat3_vec(const double A[9], const double x[3], double y[3]);
void tlbf_sys_identity_transform(tlbf_sb_transform *X);
void tlbf_sys_transform_mul(const tlbf_sb_transform *A, const tlbf_sb_transform *B,
                            tlbf_sb_transform *C);
void tlbf_sys_transform_inv(const tlbf_sb_transform *A, tlbf_sb_transform *C);
void tlbf_sys_frame_to_transform(const tlbf_frame_desc *f, tlbf_sb_transform *X);
void tlbf_sys_rotation_about(const double k[3], double a, double R[9]);
int tlbf_sys_normalize3(const double a[3], double out[3]);
double tlbf_sys_cross_norm(const double a[3], const double b[3]);
void tlbf_sys_joint_X_FM(const tlbf_joint_desc *j, const double *qd, tlbf_sb_transform *X);

/* ---------------------------------------------------------- system.c */

int tlbf_sys_state_alloc(const tlbf_system *sys, tlbf_state **st, tlbf_error *err);
/* st->qd/ud from the state's system coordinates (see system.c). */
void tlbf_sys_fill_desc(const tlbf_system *sys, tlbf_state *st, int all_dependents);

/* ---------------------------------------------------- system_query.c */

/* st->D (n_coords x n: d q_desc / d q_sys) from st->qd, which the caller
 * fills first (tlbf_sys_fill_desc(sys, st, 0)). */
void tlbf_sys_fill_D(const tlbf_system *sys, tlbf_state *st);

/* One of a joint's six axes (three rotations, then three translations, in
 * F): its direction, value and partial derivatives with respect to the
 * description coordinates it depends on. */
typedef struct tlbf_sys_axis {
    double dir[3];
    double value;
    int n;
    int coord[6];
    double dvalue[6];
} tlbf_sys_axis;
/* Custom joints from their functions, the others as identity functions of
 * their coordinates (PIN z; UNIVERSAL x, y; GIMBAL/BALL x, y, z; FREE adds
 * translations); qd holds every description coordinate. */
void tlbf_sys_joint_axes(const tlbf_joint_desc *j, const double *qd, tlbf_sys_axis ax[6]);

/* ----------------------------------------------------------- muscle_*.c */

#include "tlbf_muscle.h"

/* One muscle's path: its layout for the engine and the buffers of one
 * evaluation, all sized at create. */
typedef struct tlbf_msys_path {
    int desc_index;            /* muscle in the description */
    tlbf_path_layout layout;   /* n_points = listed points, wraps = active wraps */
    tlbf_path_wrap *wraps;     /* n_wraps */
    int *wrap_object;          /* n_wraps: description wrap object of each */
    int *active;               /* n_points: listed index of each active point */
    double *points;            /* 3 n_points: active points in ground */
    tlbf_pose *wrap_pose;      /* n_wraps */
    double *point_force;       /* 3 n_points */
    double *wrap_force;        /* 6 n_wraps */
    int *contact;              /* n_wraps */
    double *polyline;          /* 3 max_polyline */
    tlbf_path_input in;
    tlbf_path_solution out;
} tlbf_msys_path;

struct tlbf_muscle_set {
    const tlbf_system *sys;
    tlbf_path_engine engine;
    int r, n, nc, p, nd, nb; /* muscles, coordinates, rows, independents, desc coords, bodies */
    tlbf_msys_path *paths;   /* r */
    tlbf_muscle **muscles;   /* r */
    int n_surfaces;
    tlbf_wrap_surface *surfaces; /* one per active description wrap object */
    int *surface_of_object;      /* desc wrap object -> surface, -1 inactive */
    tlbf_sb_transform *wrap_frame; /* desc wrap object: its frame in its body */
    tlbf_sb_paths *sb_paths;     /* TLBF_PATHS_SIMBODY */
    int has_moving;              /* some path point moves with coordinates */
    int arc_samples;             /* drawn per analytic arc; 0: TLBF_WRAP_ARC_SAMPLES */
    /* per-evaluation workspaces */
    double *qd;                  /* nd: every description coordinate */
    tlbf_sb_transform *pose;     /* nb: body poses of this evaluation */
    int *pose_done;              /* nb */
    double *wrench;              /* 6 r nb: per muscle and body, moment about the body
                                    origin then force, of a unit tension */
    unsigned char *wrench_used;  /* r nb */
    double *g_desc;              /* nd r: moving-point terms per description coordinate */
    double *Jb;                  /* 6 n nb: frame Jacobian of each body at its origin */
    unsigned char *J_done;       /* nb */
    int *depth_order;            /* nb: bodies, deepest first */
    unsigned char *derives_parent; /* nb: J of the parent follows from this body's */
    double *length, *L, *u;      /* r, r n, n */
    unsigned char *solved;       /* r: the engine solved the path in the last evaluation */
    int *indep, *dep;            /* p, nc */
    double *Phi, *A, *X, *E;     /* nc n, nc nc, nc p, n p */
    int *ipiv;                   /* nc */
    /* body kinematics composed from the joints (muscle_kinematics.c) */
    tlbf_muscle_kinematics kinematics; /* the route in use */
    int tree_ok;                 /* every joint a path depends on allows the tree route */
    int n_tree;                  /* bodies the paths depend on, ground excluded */
    int *tree_order;             /* n_tree: those bodies, each after its parent */
    tlbf_sb_transform *X_PF;     /* nb: each body's joint frame in its parent */
    tlbf_sb_transform *X_MB;     /* nb: the body in its joint's moving frame */
};

/* Evaluate every path at the state's configuration into set->length and,
 * when `jacobian`, set->L (muscle_paths.c). A path the engine cannot solve
 * gets NaN entries and solved[i] = 0; the others are still evaluated, and
 * the first such error is returned (muscle_paths.c). */
int tlbf_msys_eval_paths(tlbf_muscle_set *set, tlbf_state *st, int jacobian, tlbf_error *err);

/* muscle_kinematics.c: which bodies the paths depend on, their order and
 * joint frames, and whether the tree route can serve them (at create). */
int tlbf_msys_kinematics_init(tlbf_muscle_set *set, tlbf_error *err);
/* Every such body's pose into set->pose and, when `jacobian`, its frame
 * Jacobian at its origin into set->Jb (J_done set), from set->qd and
 * st->D (filled by the caller), with no call into Simbody. */
void tlbf_msys_tree_kinematics(tlbf_muscle_set *set, const tlbf_state *st, int jacobian);

#endif
