/* mujoco_rig.h - MuJoCo as the outside reference for tlbf's path engines on
 * spheres and cylinders (docs/paths.md, "How the engines compare"), shared by
 * tests/test_mujoco_paths.c and build/bench_paths.
 *
 * A rig is one small MJCF model with one spatial tendon (via sites, a sphere
 * or a cylinder geom with a side site), written to a folder and loaded with
 * mj_loadXML, together with the same path in tlbf's terms: a wrap surface
 * whose quadrant is the side site's side, a layout, and an input filled from
 * MuJoCo's own kinematics (site_xpos, geom_xpos, geom_xmat). Both sides thus
 * solve the same geometry; the rig maps an engine's unit-tension forces to
 * moment arms about MuJoCo's hinges (xanchor, xaxis):
 *     r_j = sum over points moved by j   a_j . ((p - c_j) x F_p)
 *         + sum over surfaces moved by j a_j . (M_S + (o_S - c_j) x F_S),
 * which is -dl/dq_j; MuJoCo's ten_J is +dl/dq, so its moment arms are
 * -ten_J. Side sites sit at three radii along the quadrant axis of the
 * surface's frame, on the surface's body: where the straight line crosses
 * the surface, MuJoCo then takes the tangent pair on that side, as OpenSim's
 * quadrant does. Where they differ (a line that clears a sphere on the far
 * side of the side site: MuJoCo wraps it round the side site, OpenSim does
 * not) is left to the caller to detect (tlbf_mjrig_mujoco_on_quadrant). */
#ifndef TLBF_MUJOCO_RIG_H
#define TLBF_MUJOCO_RIG_H

#include "tlbf_base.h"

#include <mujoco/mujoco.h>

#define TLBF_MJRIG_MAX_POINTS 4
#define TLBF_MJRIG_MAX_JOINTS 4

typedef enum tlbf_mjrig_case {
    TLBF_MJRIG_VIA = 0,         /* three sites on ground and two hinged bodies */
    TLBF_MJRIG_CYLINDER_PLANAR, /* cylinder on the hinge axis, path normal to it */
    TLBF_MJRIG_CYLINDER_HELIX,  /* the same with an axial offset: a helix */
    TLBF_MJRIG_CYLINDER_MOVING, /* tilted cylinder on the moving arm, two hinges */
    TLBF_MJRIG_SPHERE_PLANAR,   /* sphere centred on the hinge axis, great-circle plane */
    TLBF_MJRIG_SPHERE_MOVING,   /* sphere on a hinged base, ball-like limb, a via site */
    TLBF_MJRIG_N_CASES
} tlbf_mjrig_case;

typedef struct tlbf_mjrig {
    const char *name; /* the case (file stem, path name) */
    mjModel *m;
    mjData *d;
    int n_joints;                    /* hinges, qpos index = joint index */
    int n_points;                    /* sites of the path */
    int site[TLBF_MJRIG_MAX_POINTS]; /* MuJoCo site ids, path order */
    int n_wraps;                     /* 0 or 1 */
    int geom;                        /* MuJoCo geom id of the wrap */
    int moved_point[TLBF_MJRIG_MAX_JOINTS][TLBF_MJRIG_MAX_POINTS];   /* joint j moves point i */
    int moved_surface[TLBF_MJRIG_MAX_JOINTS];                        /* joint j moves the geom */
    double q_lo[TLBF_MJRIG_MAX_JOINTS], q_hi[TLBF_MJRIG_MAX_JOINTS]; /* range of the case */
    /* the same path in tlbf's terms */
    tlbf_wrap_surface surface;
    tlbf_path_wrap wrap;
    tlbf_path_layout layout;
    int active[TLBF_MJRIG_MAX_POINTS];
    double points[3 * TLBF_MJRIG_MAX_POINTS];
    tlbf_pose pose;
    tlbf_path_input in;
} tlbf_mjrig;

/* Writes DIR/<case>.xml, loads it and prepares the tlbf twin. Errors name
 * the file and MuJoCo's message. */
int tlbf_mjrig_open(tlbf_mjrig *r, tlbf_mjrig_case which, const char *dir, tlbf_error *err);
void tlbf_mjrig_close(tlbf_mjrig *r);

/* qpos = q (n_joints), then MuJoCo's position stages: mj_kinematics,
 * mj_comPos (the Jacobians need them) and mj_tendon. */
void tlbf_mjrig_set_q(tlbf_mjrig *r, const double *q);
/* mj_tendon alone, on the kinematics of the last set_q (the benchmark). */
void tlbf_mjrig_tendon(tlbf_mjrig *r);

double tlbf_mjrig_mujoco_length(const tlbf_mjrig *r);
/* -ten_J: MuJoCo's moment arm about each hinge. */
void tlbf_mjrig_mujoco_moment_arms(const tlbf_mjrig *r, double *moment_arm);
/* 1 when MuJoCo's tendon wraps its geom at the last set_q. */
int tlbf_mjrig_mujoco_wrapped(const tlbf_mjrig *r);
/* 1 when OpenSim's wrap semantics claim MuJoCo's geometry: 0 when MuJoCo
 * wraps with a tangent point off the side site's half of the surface frame
 * (by more than tol), which a quadrant forbids, or wraps a sphere the
 * straight line clears on the far side of the side site, which OpenSim's
 * WrapSphere leaves straight (its WrapCylinder wraps it, as MuJoCo does). */
int tlbf_mjrig_mujoco_on_quadrant(const tlbf_mjrig *r, double tol);

/* r->in from MuJoCo's kinematics of the last set_q: site_xpos, geom pose. */
void tlbf_mjrig_fill_input(tlbf_mjrig *r);
/* The moment arms about each hinge of an engine's solution (see above). */
void tlbf_mjrig_moment_arms(const tlbf_mjrig *r, const tlbf_path_solution *s, double *moment_arm);

#endif
