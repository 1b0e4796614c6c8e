/* tlbf_mesh.h - bone surface meshes: reading every format the field uses
 * and measuring them (docs/meshes.md). Pure C over tlbf_base.h, assimp's C
 * API for the formats assimp reads, libxml2 and zlib for OpenSim's VTK
 * PolyData (.vtp), which assimp does not read. Knows nothing of Simbody or
 * of models. Libraries never print: errors come back as tlbf_error. */
#ifndef TLBF_MESH_H
#define TLBF_MESH_H

#include "tlbf_base.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A triangle mesh: shared vertices, triangles as vertex indices (0-based),
 * in the file's units and frame. Polygons are split into triangles. */
typedef struct tlbf_mesh {
    int n_vertices;
    double *vertices; /* 3 per vertex */
    int n_triangles;
    int *triangles; /* 3 per triangle */
} tlbf_mesh;

/* Read a mesh. The format comes from the extension: `.vtp` by tlbf's own
 * reader (ASCII, inline base64 binary and vtkZLibDataCompressor-compressed
 * arrays, Float32/Float64 points, Int32/Int64/UInt32/UInt64 connectivity,
 * polygons and triangle strips), anything else through assimp (STL binary
 * and ASCII, OBJ, PLY, OFF, glTF 2.0, Collada, 3MF, ... as Debian's assimp
 * reads them), with identical vertices joined and the scene's node
 * transforms applied. Errors name the file and, where the reader knows it,
 * the line and the element at fault. */
int tlbf_mesh_read(const char *path, tlbf_mesh *mesh, tlbf_error *err);

/* The .vtp reader on its own (path only names the file in messages). */
int tlbf_mesh_read_vtp_memory(const char *text, size_t size, const char *path, tlbf_mesh *mesh,
                              tlbf_error *err);

void tlbf_mesh_free(tlbf_mesh *mesh);

/* What tlbf_mesh_measure finds. */
typedef struct tlbf_mesh_properties {
    int triangles, vertices;
    int degenerate_triangles; /* repeated vertex or zero area (relative 1e-14) */
    int duplicate_triangles;  /* the same three vertices as an earlier triangle */
    int boundary_edges;       /* edges of one triangle only */
    int nonmanifold_edges;    /* edges of three or more triangles */
    int misoriented_edges;    /* edges whose two triangles run the same way */
    int closed;               /* every edge shared by exactly two triangles */
    int oriented;             /* closed and every shared edge runs both ways */
    double area;
    double bbox_min[3], bbox_max[3];
    /* Volume and the volume centroid: exact for a closed, consistently
     * oriented surface (outward normals give a positive volume); for any
     * other surface `volume_valid` is 0 and volume/centroid are the signed
     * divergence-theorem estimate only. */
    int volume_valid;
    double volume;
    double centroid[3];
    /* With a density: mass, mass centre and the inertia about the mass
     * centre (Ixx Iyy Izz Ixy Ixz Iyz, products with OpenSim's sign:
     * Ixy = -integral of x y dm), exact polyhedral integrals. */
    double density; /* 0 when not asked */
    double mass;
    double mass_center[3];
    double inertia[6];
} tlbf_mesh_properties;

/* Measure a mesh. density > 0 also gives the mass properties, which need a
 * closed, oriented surface (else TLBF_EINVAL saying which edges are open or
 * misoriented); density <= 0 skips them. NaN or infinite coordinates and
 * triangle indices out of range are errors. */
int tlbf_mesh_measure(const tlbf_mesh *mesh, double density, tlbf_mesh_properties *props,
                      tlbf_error *err);

#ifdef __cplusplus
}
#endif
#endif
