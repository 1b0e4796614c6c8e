/* tlbf_bones.h - a model's bone meshes (docs/meshes.md): the files its
 * meshes name, found as OpenSim finds them, read with meshes/ and placed in
 * their bodies' frames with the model's scale factors; each body's inertial
 * parameters against its meshes' at bone density; path points against the
 * bone surfaces (closest point, inside). Knows nothing of Simbody. */
#ifndef TLBF_BONES_H
#define TLBF_BONES_H

#include "tlbf_mesh.h"
#include "tlbf_model.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One of the model's meshes (d->meshes[model_mesh]). */
typedef struct tlbf_bone {
    int model_mesh; /* index in d->meshes */
    int body;       /* the body it is attached to (d->meshes[model_mesh].frame_body) */
    char *path;     /* the file read (search directory + name), NULL when not found */
    int twin;       /* 1: path has another extension than the model names (a note says so) */
    /* vertices in the body frame: v_body = R (scale .* v_file) + t, (R, t)
     * the mesh's offset frame; empty (0 vertices) when not found */
    tlbf_mesh mesh;
} tlbf_bone;

typedef struct tlbf_bones {
    int n; /* d->n_meshes */
    tlbf_bone *bones;
    int n_found;
} tlbf_bones;

/* Where the file a model mesh names is, OpenSim's search order: an absolute
 * name as it is; a relative one in the model's folder (d->source's), then
 * its Geometry/ folder, then each of dirs[0..n_dirs) in turn. When no
 * folder has the name, the same stem with another extension (.vtp, .stl,
 * .obj, .ply) in the same order, *twin = 1 (segmentation tools and myo_sim
 * ship STL twins of OpenSim's .vtp bones). *found is malloc'd, NULL when
 * nothing is found (then TLBF_OK too); TLBF_ENOMEM only. */
int tlbf_bones_find_file(const tlbf_model_desc *d, const char *file, const char *const *dirs,
                         int n_dirs, char **found, int *twin, tlbf_error *err);

/* Find and read every mesh of the model, vertices into the body frame. A
 * mesh not found is a note naming it, its body and the folders searched (the
 * bone stays empty); a twin is a note too. A file found but unreadable is an
 * error naming it. bones is always safe to tlbf_bones_free. */
int tlbf_bones_load(const tlbf_model_desc *d, const char *const *dirs, int n_dirs,
                    tlbf_bones *bones, tlbf_notes *notes, tlbf_error *err);
void tlbf_bones_free(tlbf_bones *bones);

/* Cortical bone, ICRP (NIST's material composition data, "Bone, Cortical
 * (ICRP)"): 1.85e3 kg/m^3. A bone's outer surface also encloses marrow
 * and cancellous bone, so its mass at this density is an upper bound for
 * the bone alone (docs/meshes.md). */
#define TLBF_BONE_DENSITY 1850.0

/* One body's inertial parameters against its meshes'. */
typedef struct tlbf_bone_check {
    int body;
    int n_meshes;       /* found meshes of the body */
    int estimate;       /* 1: some mesh is not closed and oriented: mesh figures are estimates */
    double mesh_volume; /* m^3, all the body's meshes */
    double mesh_mass;   /* density * volume */
    double mesh_mass_center[3];
    double mesh_inertia[6];      /* about mesh_mass_center, body axes, Ixx Iyy Izz Ixy Ixz Iyz */
    double mass_ratio;           /* body mass / mesh mass (NaN when the mesh mass is 0) */
    double inertia_ratio[3];     /* body Ixx Iyy Izz / mesh's (each about its own mass centre) */
    double mass_center_distance; /* |body mass centre - mesh mass centre| (m) */
} tlbf_bone_check;

/* For each body with at least one found mesh, in body order: its check.
 * *checks malloc'd (free()), *n_checks of them. density <= 0 means
 * TLBF_BONE_DENSITY. Errors: NaN coordinates, a mesh enclosing no volume. */
int tlbf_bones_check_inertia(const tlbf_model_desc *d, const tlbf_bones *bones, double density,
                             tlbf_bone_check **checks, int *n_checks, tlbf_error *err);

/* A fixed or conditional muscle path point against its body's bones. */
typedef struct tlbf_bone_point {
    int muscle, point; /* d->muscles[muscle].points[point] */
    int body;
    double distance;   /* to the closest surface point of the body's meshes (m) */
    double closest[3]; /* that point, body frame */
    double winding;    /* the winding number, summed over the body's meshes */
    int inside;        /* |winding| > 0.5 and over 1e-9 m from the surface: inside the bone */
} tlbf_bone_point;

/* Every fixed and conditional path point on a body with a found mesh (a
 * moving point's location is a function of a coordinate: not checked).
 * *points malloc'd (free()). */
int tlbf_bones_path_points(const tlbf_model_desc *d, const tlbf_bones *bones,
                           tlbf_bone_point **points, int *n_points, tlbf_error *err);

/* The closest point to p (body frame) on the surfaces of `body`'s found
 * meshes: snapped[3] and the distance moved. TLBF_EINVAL when the body has
 * no found mesh, naming it. */
int tlbf_bones_snap(const tlbf_model_desc *d, const tlbf_bones *bones, int body, const double p[3],
                    double snapped[3], double *distance, tlbf_error *err);

/* One attachment placed by tlbf_bones_attach. */
typedef struct tlbf_bone_attachment {
    int muscle, point;
    int body;
    double given[3];   /* the location the file gives (or its landmark's) */
    double snapped[3]; /* on the surface */
    double moved;      /* |snapped - given| */
} tlbf_bone_attachment;

/* Read an attachments file and carry it into the model: each entry of
 * {"attachments": [{"muscle": M, "point": "origin" | "insertion" | NAME,
 * "body": B (optional: the point's own), "location": [x, y, z] or
 * "landmark": NAME}]} is snapped to the closest point of B's meshes and
 * becomes that path point's body and location. Landmarks come from the
 * same file's "landmarks" (tlbf_mesh_landmarks_read). Errors name the file,
 * the entry and what is wrong; the model is changed only when every entry
 * is good. *placed malloc'd (free()). */
int tlbf_bones_attach(tlbf_model_desc *d, const tlbf_bones *bones, const char *path,
                      tlbf_bone_attachment **placed, int *n_placed, tlbf_error *err);

#ifdef __cplusplus
}
#endif
#endif
