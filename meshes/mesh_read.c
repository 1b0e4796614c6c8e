/* mesh_read.c - reading meshes: OpenSim's .vtp by mesh_vtp.c, every other
 * format through assimp's C API (docs/meshes.md). */
#include "mesh_internal.h"

#include <assimp/cimport.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

void tlbf_mesh_free(tlbf_mesh *mesh)
{
    if (!mesh) return;
    free(mesh->vertices);
    free(mesh->triangles);
    memset(mesh, 0, sizeof *mesh);
}

int mesh_alloc(tlbf_mesh *mesh, size_t n_vertices, size_t n_triangles, const char *path,
               tlbf_error *err)
{
    memset(mesh, 0, sizeof *mesh);
    if (n_vertices > MESH_MAX_ELEMENTS || n_triangles > MESH_MAX_ELEMENTS)
        return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                              "%s: %zu vertices and %zu triangles: more than tlbf reads (%d)", path,
                              n_vertices, n_triangles, MESH_MAX_ELEMENTS);
    mesh->vertices = malloc(3 * (n_vertices ? n_vertices : 1) * sizeof(double));
    mesh->triangles = malloc(3 * (n_triangles ? n_triangles : 1) * sizeof(int));
    if (!mesh->vertices || !mesh->triangles) {
        tlbf_mesh_free(mesh);
        return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory for %zu vertices", path,
                              n_vertices);
    }
    mesh->n_vertices = (int)n_vertices;
    mesh->n_triangles = (int)n_triangles;
    return TLBF_OK;
}

/* The whole file into memory (the .vtp reader parses from a buffer). */
static int slurp(const char *path, char **text, size_t *size, tlbf_error *err)
{
    FILE *f = fopen(path, "rb");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot open: %s", path, strerror(errno));
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap + 1);
    while (buf) {
        n += fread(buf + n, 1, cap - n, f);
        if (n < cap) break;
        if (cap >= ((size_t)1 << 31)) {
            free(buf);
            fclose(f);
            return tlbf_error_set(err, TLBF_EUNSUPPORTED, "%s: larger than 2 GiB", path);
        }
        char *grown = realloc(buf, 2 * cap + 1);
        if (!grown) free(buf);
        buf = grown;
        cap *= 2;
    }
    int failed = ferror(f);
    fclose(f);
    if (!buf) return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory reading it", path);
    if (failed) {
        free(buf);
        return tlbf_error_set(err, TLBF_EIO, "%s: read error", path);
    }
    buf[n] = '\0';
    *text = buf;
    *size = n;
    return TLBF_OK;
}

/* Every mesh of an assimp scene (node transforms already baked in by
 * aiProcess_PreTransformVertices) appended into one triangle mesh. */
static int from_scene(const struct aiScene *scene, const char *path, tlbf_mesh *mesh,
                      tlbf_error *err)
{
    size_t nv = 0, nt = 0;
    for (unsigned k = 0; k < scene->mNumMeshes; ++k) {
        const struct aiMesh *m = scene->mMeshes[k];
        nv += m->mNumVertices;
        for (unsigned f = 0; f < m->mNumFaces; ++f)
            if (m->mFaces[f].mNumIndices >= 3) nt += m->mFaces[f].mNumIndices - 2;
    }
    if (nt == 0)
        return tlbf_error_set(err, TLBF_EPARSE, "%s: no triangles in the file (%zu vertices)", path,
                              nv);
    int rc = mesh_alloc(mesh, nv, nt, path, err);
    if (rc) return rc;
    size_t v0 = 0, t = 0;
    for (unsigned k = 0; k < scene->mNumMeshes; ++k) {
        const struct aiMesh *m = scene->mMeshes[k];
        for (unsigned v = 0; v < m->mNumVertices; ++v) {
            mesh->vertices[3 * (v0 + v) + 0] = m->mVertices[v].x;
            mesh->vertices[3 * (v0 + v) + 1] = m->mVertices[v].y;
            mesh->vertices[3 * (v0 + v) + 2] = m->mVertices[v].z;
        }
        for (unsigned f = 0; f < m->mNumFaces; ++f) {
            const struct aiFace *face = &m->mFaces[f];
            for (unsigned c = 2; c < face->mNumIndices; ++c) { /* a fan, as polygons come */
                const unsigned idx[3] = {face->mIndices[0], face->mIndices[c - 1],
                                         face->mIndices[c]};
                for (int i = 0; i < 3; ++i) {
                    if (idx[i] >= m->mNumVertices) {
                        tlbf_mesh_free(mesh);
                        return tlbf_error_set(err, TLBF_EPARSE,
                                              "%s: mesh %u face %u refers to vertex %u of %u", path,
                                              k, f, idx[i], m->mNumVertices);
                    }
                    mesh->triangles[3 * t + i] = (int)(v0 + idx[i]);
                }
                ++t;
            }
        }
        v0 += m->mNumVertices;
    }
    return TLBF_OK;
}

/* Vertices at the same position joined, here rather than by assimp's
 * aiProcess_JoinIdenticalVertices: that keeps corners apart whose normals
 * differ (STL gives each facet's corners the facet normal, so every
 * triangle would stand alone) and merges a NaN vertex into another, which
 * would hide it. */
static uint64_t position_hash(const double *p)
{
    uint64_t h = 1469598103934665603ull; /* FNV-1a over the coordinates' bits */
    for (int i = 0; i < 3; ++i) {
        uint64_t b = 0;
        const double x = p[i] == 0.0 ? 0.0 : p[i]; /* -0 and 0 are one position */
        memcpy(&b, &x, sizeof b);
        for (int k = 0; k < 8; ++k) {
            h ^= (b >> (8 * k)) & 0xff;
            h *= 1099511628211ull;
        }
    }
    return h;
}

/* An open-addressing table of the positions kept so far: linear time. */
static int weld(tlbf_mesh *m, const char *path, tlbf_error *err)
{
    const size_t n = (size_t)m->n_vertices;
    size_t cap = 16;
    while (cap < 2 * n)
        cap *= 2;
    int *slot = malloc(cap * sizeof *slot), *id = malloc((n + 1) * sizeof *id);
    if (!slot || !id) {
        free(slot);
        free(id);
        tlbf_mesh_free(m);
        return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory joining vertices", path);
    }
    for (size_t k = 0; k < cap; ++k)
        slot[k] = -1;
    int kept = 0;
    double *v = m->vertices;
    for (size_t k = 0; k < n; ++k) {
        const double *p = v + 3 * k;
        size_t s = (size_t)(position_hash(p) & (cap - 1));
        while (slot[s] >= 0) {
            const double *q = v + 3 * slot[s];
            if (q[0] == p[0] && q[1] == p[1] && q[2] == p[2]) break;
            s = (s + 1) & (cap - 1);
        }
        if (slot[s] < 0) {
            memmove(v + 3 * kept, p, 3 * sizeof *v); /* kept <= k: in place */
            slot[s] = kept++;
        }
        id[k] = slot[s];
    }
    for (int t = 0; t < 3 * m->n_triangles; ++t)
        m->triangles[t] = id[m->triangles[t]];
    m->n_vertices = kept;
    free(slot);
    free(id);
    return TLBF_OK;
}

static int read_with_assimp(const char *path, tlbf_mesh *mesh, tlbf_error *err)
{
    /* no aiProcess_Triangulate: its assertion aborts on some damaged PLY files;
     * from_scene splits polygons itself */
    const unsigned flags = aiProcess_PreTransformVertices;
    int rc = mesh_guard_before(path, strrchr(path, '.'), err);
    if (rc) return rc;
    const struct aiScene *scene = aiImportFile(path, flags);
    if (!scene) {
        const char *why = aiGetErrorString();
        return tlbf_error_set(err, TLBF_EPARSE, "%s: not a mesh assimp can read: %s", path,
                              why && why[0] ? why : "no reason given");
    }
    rc = from_scene(scene, path, mesh, err);
    aiReleaseImport(scene);
    if (rc) return rc;
    for (int v = 0; v < mesh->n_vertices; ++v)
        if (!tlbf_all_finite(mesh->vertices + 3 * v, 3)) {
            tlbf_mesh_free(mesh);
            return tlbf_error_set(err, TLBF_ENUMERIC,
                                  "%s: vertex %d has a NaN or infinite coordinate", path, v);
        }
    return weld(mesh, path, err);
}

int tlbf_mesh_read(const char *path, tlbf_mesh *mesh, tlbf_error *err)
{
    memset(mesh, 0, sizeof *mesh);
    int rc = tlbf_check_input_file(path, "mesh", err);
    if (rc) return rc;
    const char *dot = strrchr(path, '.');
    if (dot && strcasecmp(dot, ".vtp") == 0) {
        char *text = NULL;
        size_t size = 0;
        rc = slurp(path, &text, &size, err);
        if (rc) return rc;
        rc = tlbf_mesh_read_vtp_memory(text, size, path, mesh, err);
        free(text);
        return rc;
    }
    return read_with_assimp(path, mesh, err);
}
