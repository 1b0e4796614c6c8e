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
    int mass_valid; /* 1: closed, oriented surface; 0: tlbf_mesh_measure_estimate's estimate */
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

/* The same, but a surface that is not closed and oriented gets mass
 * properties too: the divergence-theorem estimate, mass_valid 0 (bone
 * meshes shipped with models often have small holes). */
int tlbf_mesh_measure_estimate(const tlbf_mesh *mesh, double density,
                               tlbf_mesh_properties *props, tlbf_error *err);


/* ------------------------------------------------- surface queries */

/* The closest point of the surface to p (brute force over the triangles):
 * closest[3], its distance and triangle (either pointer may be NULL).
 * TLBF_EINVAL for an empty mesh or a non-finite p. */
int tlbf_mesh_closest_point(const tlbf_mesh *mesh, const double p[3], double closest[3],
                            double *distance, int *triangle, tlbf_error *err);

/* The generalized winding number of the surface about p: the triangles'
 * signed solid angles over 4 pi (Van Oosterom and Strackee 1983). 1 inside
 * a closed outward surface, 0 outside, -1 inside an inward one, and close
 * to those across small holes, which bone meshes often have; "inside" is
 * |w| > 0.5. */
double tlbf_mesh_winding_number(const tlbf_mesh *mesh, const double p[3]);

/* ------------------------------------------------------- regions */

/* Named points on a mesh (a landmarks file, docs/meshes.md). */
typedef struct tlbf_mesh_landmark {
    char *name;
    double point[3];
} tlbf_mesh_landmark;

/* Read {"landmarks": [{"name": N, "location": [x, y, z]}, ...]} (other
 * top-level keys are left to other readers). Errors name the file and the
 * entry. *landmarks malloc'd; free with tlbf_mesh_landmarks_free. */
int tlbf_mesh_landmarks_read(const char *path, tlbf_mesh_landmark **landmarks, int *n,
                             tlbf_error *err);
void tlbf_mesh_landmarks_free(tlbf_mesh_landmark *landmarks, int n);

typedef enum tlbf_mesh_region_kind {
    TLBF_REGION_ALL = 0, /* "all" */
    TLBF_REGION_BOX,     /* "box:XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX" */
    TLBF_REGION_BALL,    /* "ball:X,Y,Z,R" */
    TLBF_REGION_NEAR     /* "near:NAME[+NAME...],R": within R of any landmark named */
} tlbf_mesh_region_kind;

typedef struct tlbf_mesh_region {
    tlbf_mesh_region_kind kind;
    double lo[3], hi[3];  /* box */
    double radius;        /* ball, near */
    int n_centers;        /* ball: 1; near: the landmarks named */
    double centers[16][3];
} tlbf_mesh_region;

/* Parse a --region SPEC (landmarks may be NULL when SPEC names none).
 * Errors quote SPEC and say what is wrong ("near: no landmark 'x' in the
 * landmarks given (head, trochlea)"). */
int tlbf_mesh_region_parse(const char *spec, const tlbf_mesh_landmark *landmarks, int n_landmarks,
                           tlbf_mesh_region *region, tlbf_error *err);

/* The vertices of mesh inside region: *points malloc'd (3 per point), *n. */
int tlbf_mesh_region_points(const tlbf_mesh *mesh, const tlbf_mesh_region *region,
                            double **points, int *n, tlbf_error *err);

/* ------------------------------------------------------- fitting */

/* A wrap surface fitted to points: the shape's frame (origin `center`,
 * axes R's columns: the cylinder's and the torus's axis is z, the
 * ellipsoid's semi-axes lie along x, y, z; OpenSim's conventions), in the
 * points' frame. */
typedef struct tlbf_mesh_fit {
    tlbf_wrap_type shape;
    double center[3];
    double R[9];            /* column-major */
    double rotation_xyz[3]; /* R as OpenSim body-fixed X-Y-Z angles */
    double radius;          /* sphere, cylinder; torus: the tube's (inner_radius) */
    double ring_radius;     /* torus: centre circle's (outer_radius) */
    double radii[3];        /* ellipsoid semi-axes */
    double length;          /* cylinder: the inliers' extent along the axis */
    int n_points;           /* points given */
    int n_inliers;          /* |distance| <= 3 robust sigma */
    double rms;             /* root mean square distance, all points */
    double inlier_rms;      /* root mean square distance, inliers */
    double max_distance;    /* largest |distance| */
    double sigma;           /* robust scale: 1.4826 median |distance| */
    int iterations;         /* reweighting rounds */
    int settled;            /* 1: the weights settled; 0: the round limit (40) ended it */
} tlbf_mesh_fit;

/* Fewest points tlbf_mesh_fit takes for a shape (twice its parameters). */
int tlbf_mesh_fit_min_points(tlbf_wrap_type shape);

/* Robust least-squares fit of `shape` to points[0..3n): the orthogonal
 * (geometric) distance of each point to the surface, minimized by GSL's
 * gsl_multifit_nlinear (trust-region Levenberg-Marquardt) inside
 * iteratively reweighted least squares with Cauchy weights, so outliers
 * (a neighbouring bone surface in the region) count little. Errors: too
 * few points (TLBF_EINVAL, with the count and the minimum), NaN points
 * (TLBF_ENUMERIC), no convergence or a degenerate fit (TLBF_ENUMERIC). */
int tlbf_mesh_fit_shape(const double *points, int n, tlbf_wrap_type shape, tlbf_mesh_fit *fit,
                        tlbf_error *err);

/* The signed orthogonal distance of p to the fitted surface (positive
 * outside): the residual tlbf_mesh_fit_shape minimizes. */
double tlbf_mesh_fit_distance(const tlbf_mesh_fit *fit, const double p[3]);

#ifdef __cplusplus
}
#endif
#endif
