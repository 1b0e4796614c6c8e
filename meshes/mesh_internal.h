/* mesh_internal.h - shared by the files of meshes/ only. */
#ifndef TLBF_MESH_INTERNAL_H
#define TLBF_MESH_INTERNAL_H

#include "tlbf_mesh.h"

/* The most vertices or triangles a mesh may have (int indices, and a
 * hostile header must not allocate gigabytes). */
#define MESH_MAX_ELEMENTS 50000000

/* mesh with room for the given counts (n_vertices, n_triangles set). */
int mesh_alloc(tlbf_mesh *mesh, size_t n_vertices, size_t n_triangles, const char *path,
               tlbf_error *err);

/* Checks before assimp reads path (mesh_guard.c): a damaged 3MF archive,
 * an ASCII OFF or PLY file with fewer lines than its header declares, an
 * ASCII STL without 'endsolid' or with a vertex or normal line that does
 * not hold three numbers. */
int mesh_guard_before(const char *path, const char *ext, tlbf_error *err);

#endif
