/* views_internal.h - private to core/views: the pieces of the assimp
 * export shared by export.c and export_gltf.c. */
#ifndef TLBF_VIEWS_INTERNAL_H
#define TLBF_VIEWS_INTERNAL_H

#include <assimp/scene.h>

#include "tlbf_views.h"

/* Free a node tree, a whole aiScene built by export.c (calloc'ed). */
void views_node_free(struct aiNode *n);
void views_scene_free(struct aiScene *s);

/* The motion as one aiAnimation: each body node keyed at every frame, each
 * frame's muscle group scaled to 1 at its time and to 0 otherwise. */
int views_build_animation(const tlbf_scene *sc, struct aiScene *s);

/* Rewrite the body nodes' poses of the written glTF (or GLB) in double
 * precision from frame 0 (translation and rotation quaternion). */
int views_patch_gltf(const tlbf_scene *sc, const char *path, int binary, tlbf_error *err);

/* Unit quaternion (x, y, z, w) of a column-major rotation matrix. */
void views_quaternion(const double R[9], double q[4]);

#endif
