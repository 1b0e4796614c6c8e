/* tlbf_views.h - pictures of a model made from the solver's own data
 * (docs/views.md): a scene (bones as meshes in their body poses, muscle
 * paths as polylines through the computed wrap contacts, wrap surfaces,
 * frames and path points) at one state or over a motion; exported through
 * assimp (glTF, GLB, OBJ, PLY), rendered offscreen through Mesa (PNG), and
 * written as data for the browser viewer. Libraries never print: errors
 * come back as tlbf_error, remarks (a mesh not found) as notes. */
#ifndef TLBF_VIEWS_H
#define TLBF_VIEWS_H

#include "tlbf_base.h"
#include "tlbf_dynamics.h"
#include "tlbf_io.h"
#include "tlbf_mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ================================================================ scene */

/* Points drawn inside each wrapped arc by default: enough that the
 * polyline's length is the path length to 1e-7 m on the shipped models. */
#define TLBF_SCENE_ARC_SAMPLES 400

typedef struct tlbf_scene_options {
    int arc_samples;          /* <= 0: TLBF_SCENE_ARC_SAMPLES */
    int no_meshes;            /* 1: draw no bones */
    const char *geometry_dir; /* searched after the model's folder and its Geometry/;
                                 also for <body>.{vtp,stl,obj,ply} of bodies the model
                                 gives no mesh (NULL: none) */
    int n_bones;              /* extra bones: bone_file[k] drawn in body bone_body[k] */
    const char *const *bone_body;
    const char *const *bone_file;
} tlbf_scene_options;

/* One bone: a mesh with its vertices in the body frame (the model's mesh
 * offset and scale applied). */
typedef struct tlbf_scene_bone {
    int body; /* description body */
    char *file;
    tlbf_mesh mesh;
} tlbf_scene_bone;

/* One moment of the scene: the body poses (description bodies, ground
 * first) and each muscle's polyline in ground, its computed path length and
 * the value that colours it (NaN: none). */
typedef struct tlbf_scene_frame {
    double time;
    tlbf_sb_transform *body_pose; /* n_bodies */
    double *length;               /* n_muscles: the path engine's length (m) */
    double *value;                /* n_muscles */
    int *poly_start;              /* n_muscles + 1: offsets into poly (points) */
    double *poly;                 /* 3 per point */
    double *point;                /* 3 per listed path point of every muscle, in ground
                                     (NaN for an inactive conditional point) */
    double *moment_arm;           /* n_muscles x n_independent, column-major (m) */
} tlbf_scene_frame;

typedef struct tlbf_scene {
    const tlbf_system *sys; /* not owned */
    tlbf_muscle_set *muscles;
    int n_bodies, n_muscles, n_points, n_independent;
    int n_bones;
    tlbf_scene_bone *bones;
    int n_frames, cap_frames;
    tlbf_scene_frame *frames;
    char *value_label; /* what value colours ("activation"); NULL: none */
    double value_max;  /* largest value seen (colour scale) */
    int n_unsolved;    /* muscle paths the engine could not solve, over all frames
                          (drawn without; the first message below) */
    char unsolved_message[TLBF_ERROR_MESSAGE_SIZE + 64];
} tlbf_scene;

/* A scene of the system's model with no frames yet. Bones are read now:
 * one that cannot be found or read is left out with a note naming it and
 * why (the scene is drawn without it). notes may be NULL. */
int tlbf_scene_create(const tlbf_system *sys, const tlbf_scene_options *opt, tlbf_scene **scene,
                      tlbf_notes *notes, tlbf_error *err);
void tlbf_scene_free(tlbf_scene *scene);

/* Append the frame of the state's configuration (muscle values may be
 * NULL). A path the engine cannot solve is left out of the frame (polyline
 * empty, length NaN) and counted in n_unsolved; other failures are errors. */
int tlbf_scene_add_state(tlbf_scene *scene, tlbf_state *st, const double *values, tlbf_error *err);

/* Frames of a motion (.mot/.sto coordinates by name; degrees converted when
 * the header says so) sampled at fps from its first to its last time, the
 * coordinates linearly interpolated (fps <= 0: the motion's own rows). A
 * table none of whose columns is a coordinate of the model is an error
 * naming the file and the model ("a motion for another model"); model
 * coordinates it lacks keep their default values, with a note. `values`
 * (may be NULL) colours the muscles: columns named after muscles, sampled
 * at the same times; label names it. */
int tlbf_scene_add_motion(tlbf_scene *scene, const tlbf_table *motion, const char *motion_path,
                          double fps, const tlbf_table *values, const char *label,
                          tlbf_notes *notes, tlbf_error *err);

/* Set one coordinate row of a table (by name, as tlbf_scene_add_motion) into
 * the state, dependents assembled. Used for --state files (row 0). */
int tlbf_scene_state_from_table(const tlbf_system *sys, const tlbf_table *t, const char *path,
                                int row, tlbf_state *st, tlbf_notes *notes, tlbf_error *err);

/* Length of polyline `muscle` of frame f (sum of its segments). */
double tlbf_scene_polyline_length(const tlbf_scene *scene, int f, int muscle);

/* ======================================================== shapes, colour */

/* A wrap surface as triangles in its own frame (sphere, cylinder, ellipsoid,
 * torus at the description's sizes). Caller frees with tlbf_mesh_free. */
int tlbf_scene_wrap_mesh(const tlbf_wrap_object_desc *w, tlbf_mesh *mesh, tlbf_error *err);

/* Muscle colour for value v of vmax (NaN: the muscle red of OpenSim's GUI;
 * else blue -> red as v / vmax goes 0 -> 1). */
void tlbf_scene_muscle_color(double v, double vmax, float rgb[3]);

/* =============================================================== export */

/* Write the scene to path; the format is the extension's: .gltf (with its
 * .bin beside), .glb, .obj, .ply. One frame: a static scene; several: the
 * bodies as nodes animated over the frames and each frame's muscle lines
 * shown at their time only (glTF; OBJ/PLY get the first frame). Written by
 * assimp's exporter; node matrices in glTF are then rewritten in double
 * precision (assimp keeps single). Errors name the path and the cause. */
int tlbf_scene_export(const tlbf_scene *scene, const char *path, tlbf_error *err);

/* ================================================================ render */

typedef enum tlbf_view_dir {
    TLBF_VIEW_FRONT = 0, /* from +x (anterior) */
    TLBF_VIEW_SIDE,      /* from +z (right side) */
    TLBF_VIEW_TOP,       /* from +y */
    TLBF_VIEW_ISO
} tlbf_view_dir;

/* "front", "side", "top", "iso" -> the direction, -1 when unknown. */
int tlbf_view_dir_from_name(const char *name);

typedef struct tlbf_render_options {
    int width, height; /* pixels (<= 0: 1280 x 960) */
    tlbf_view_dir view;
    int frame;             /* scene frame to draw */
    const char *mask_body; /* not NULL: draw only this body's bones, white on black,
                                 unlit (a mask for tests and compositing) */
    const double *fit_box; /* not NULL: min[3], max[3] the camera frames; else the
                                 bounding box of the frame */
} tlbf_render_options;

/* Render frame opt->frame offscreen (Mesa's OSMesa, software) into rgba
 * (width * height * 4 bytes, top row first). */
int tlbf_scene_render(const tlbf_scene *scene, const tlbf_render_options *opt, unsigned char *rgba,
                      tlbf_error *err);

/* Write an RGBA image as PNG (libpng). */
int tlbf_png_write(const char *path, int width, int height, const unsigned char *rgba,
                   tlbf_error *err);

/* The bounding box of frame f (bones, muscles, wrap surfaces). */
void tlbf_scene_bounds(const tlbf_scene *scene, int f, double lo[3], double hi[3]);

/* ================================================================= page */

/* The scene as the browser viewer's data (docs/views.md): a JavaScript file
 * `window.TLBF_SCENE = {...};` (a script, not JSON, so the page opened from
 * disk can load it without a server). results (n_results tables, may be 0)
 * add columns the page colours by and plots. */
int tlbf_scene_write_page_data(const tlbf_scene *scene, const char *path, int n_results,
                               const tlbf_table *results, const char *const *result_names,
                               tlbf_error *err);

#ifdef __cplusplus
}
#endif
#endif
