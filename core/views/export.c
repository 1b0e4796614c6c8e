/* export.c - a scene as an assimp aiScene, written by assimp's exporter
 * (glTF 2.0 text or binary, OBJ, PLY), a motion as a glTF animation
 * (docs/views.md). assimp stores transforms in single precision; the
 * glTF node poses are rewritten afterwards in double (export_patch.c) so
 * that the file holds the solver's poses exactly. */
#include <assimp/cexport.h>
#include <assimp/cimport.h>
#include <assimp/scene.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "views_internal.h"

enum { MAT_BONE, MAT_WRAP, MAT_MUSCLE, MAT_MARKER, MAT_AXES, N_MATERIALS };

typedef struct builder {
    struct aiMesh **meshes;
    unsigned n_meshes, cap_meshes;
    int failed;
} builder;

static void set_name(struct aiString *s, const char *name)
{
    size_t n = strlen(name);
    if (n >= sizeof s->data) n = sizeof s->data - 1;
    memcpy(s->data, name, n);
    s->data[n] = '\0';
    s->length = (ai_uint32)n;
}

static void add_property(struct aiMaterial *m, const char *key, enum aiPropertyTypeInfo type,
                         const void *data, unsigned size)
{
    struct aiMaterialProperty *p = calloc(1, sizeof *p);
    struct aiMaterialProperty **list =
        realloc(m->mProperties, (m->mNumProperties + 1) * sizeof *list);
    char *copy = malloc(size);
    if (!p || !list || !copy) {
        free(p);
        free(copy);
        if (list) m->mProperties = list;
        return;
    }
    set_name(&p->mKey, key);
    p->mType = type;
    p->mDataLength = size;
    memcpy(copy, data, size);
    p->mData = copy;
    m->mProperties = list;
    m->mProperties[m->mNumProperties++] = p;
    m->mNumAllocated = m->mNumProperties;
}

static struct aiMaterial *material(const char *name, const float rgba[4])
{
    struct aiMaterial *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    /* an aiString property: 32-bit length, the characters, a terminating 0 */
    char buf[256];
    ai_uint32 n = (ai_uint32)strlen(name);
    memcpy(buf, &n, sizeof n);
    memcpy(buf + sizeof n, name, n + 1);
    add_property(m, "?mat.name", aiPTI_String, buf, (unsigned)(sizeof n + n + 1));
    add_property(m, "$clr.diffuse", aiPTI_Float, rgba, 3 * sizeof(float));
    const float base[4] = {rgba[0], rgba[1], rgba[2], 1.0f}; /* alpha is the opacity */
    add_property(m, "$clr.base", aiPTI_Float, base, sizeof base);
    add_property(m, "$mat.opacity", aiPTI_Float, &rgba[3], sizeof(float));
    const float metallic = 0.0f, rough = 0.75f;
    add_property(m, "$mat.metallicFactor", aiPTI_Float, &metallic, sizeof metallic);
    add_property(m, "$mat.roughnessFactor", aiPTI_Float, &rough, sizeof rough);
    const int two_sided = rgba[3] < 1.0f;
    add_property(m, "$mat.twosided", aiPTI_Integer, &two_sided, sizeof two_sided);
    return m;
}

/* A new mesh of n vertices and faces of k indices each; its index. */
static int new_mesh(builder *b, const char *name, unsigned nv, unsigned nf, unsigned k,
                    unsigned mat, struct aiMesh **out)
{
    if (b->n_meshes == b->cap_meshes) {
        unsigned cap = b->cap_meshes ? 2 * b->cap_meshes : 64;
        struct aiMesh **nm = realloc(b->meshes, cap * sizeof *nm);
        if (!nm) return b->failed = 1, -1;
        b->meshes = nm;
        b->cap_meshes = cap;
    }
    struct aiMesh *m = calloc(1, sizeof *m);
    if (!m) return b->failed = 1, -1;
    b->meshes[b->n_meshes] = m;
    set_name(&m->mName, name);
    m->mPrimitiveTypes = k == 1 ? aiPrimitiveType_POINT
        : k == 2                ? aiPrimitiveType_LINE
                                : aiPrimitiveType_TRIANGLE;
    m->mMaterialIndex = mat;
    m->mNumVertices = nv;
    m->mNumFaces = nf;
    m->mVertices = calloc(nv ? nv : 1, sizeof *m->mVertices);
    m->mFaces = calloc(nf ? nf : 1, sizeof *m->mFaces);
    unsigned *idx = calloc((size_t)nf * k + 1, sizeof *idx);
    if (!m->mVertices || !m->mFaces || !idx) {
        free(idx);
        return b->failed = 1, -1;
    }
    for (unsigned f = 0; f < nf; ++f) {
        m->mFaces[f].mNumIndices = k;
        m->mFaces[f].mIndices = idx + (size_t)f * k;
    }
    *out = m;
    return (int)b->n_meshes++;
}

static int mesh_from(builder *b, const char *name, const tlbf_mesh *src, unsigned mat)
{
    struct aiMesh *m;
    int id = new_mesh(b, name, (unsigned)src->n_vertices, (unsigned)src->n_triangles, 3, mat, &m);
    if (id < 0) return -1;
    for (int v = 0; v < src->n_vertices; ++v) {
        const double *x = src->vertices + 3 * v;
        m->mVertices[v] = (struct aiVector3D){(float)x[0], (float)x[1], (float)x[2]};
    }
    for (int t = 0; t < src->n_triangles; ++t)
        for (int k = 0; k < 3; ++k)
            m->mFaces[t].mIndices[k] = (unsigned)src->triangles[3 * t + k];
    return id;
}

/* assimp's exporter joins vertices closer than 1e-5 (JoinIdenticalVertices,
 * which glTF export enforces), which would move points of finely sampled
 * arcs; points closer than this to the last kept one are left out instead,
 * which on a smooth arc changes the length by less than 1e-11 m. */
#define LINE_MIN_SPACING 2.5e-5

static double gap(const double *a, const double *b)
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                (a[2] - b[2]) * (a[2] - b[2]));
}

/* One line mesh of n_lines polylines: line k runs through points
 * start[k] .. start[k+1]-1 of pts in colour rgb[3k..3k+2] (points too close to the
 * last kept one left out). */
static int line_mesh(builder *b, const char *name, int n_lines, const int *start, const double *pts,
                     const float *rgb)
{
    const int n = start[n_lines];
    int *keep = malloc(((size_t)n + 1) * sizeof *keep),
        *line = malloc(((size_t)n + 1) * sizeof *line);
    int nk = 0, ns = 0;
    if (!keep || !line) return free(keep), free(line), b->failed = 1, -1;
    for (int l = 0; l < n_lines; ++l) {
        const int first = nk;
        for (int v = start[l]; v < start[l + 1]; ++v) {
            if (nk > first && gap(pts + 3 * keep[nk - 1], pts + 3 * v) < LINE_MIN_SPACING) {
                if (v + 1 < start[l + 1]) continue;
                if (nk - first > 1) --nk; /* the end point stays; the one before it goes */
            }
            line[nk] = l;
            keep[nk++] = v;
        }
        if (nk - first < 2) nk = first; /* nothing to draw */
        ns += nk > first ? nk - first - 1 : 0;
    }
    struct aiMesh *m;
    int id = new_mesh(b, name, (unsigned)nk, (unsigned)ns, 2, MAT_MUSCLE, &m);
    if (id >= 0) m->mColors[0] = calloc(nk ? (size_t)nk : 1, sizeof *m->mColors[0]);
    if (id < 0 || !m->mColors[0]) return free(keep), free(line), b->failed = 1, -1;
    for (int v = 0, s = 0; v < nk; ++v) {
        const double *x = pts + 3 * keep[v];
        const float *c = rgb + 3 * line[v];
        m->mVertices[v] = (struct aiVector3D){(float)x[0], (float)x[1], (float)x[2]};
        m->mColors[0][v] = (struct aiColor4D){c[0], c[1], c[2], 1.0f};
        if (v + 1 < nk && line[v + 1] == line[v])
            m->mFaces[s].mIndices[0] = (unsigned)v, m->mFaces[s++].mIndices[1] = (unsigned)v + 1;
    }
    free(keep);
    free(line);
    return id;
}

static struct aiNode *node(const char *name, struct aiNode *parent)
{
    struct aiNode *n = calloc(1, sizeof *n);
    if (!n) return NULL;
    set_name(&n->mName, name);
    n->mTransformation.a1 = n->mTransformation.b2 = n->mTransformation.c3 = n->mTransformation.d4 =
        1.0f;
    n->mParent = parent;
    return n;
}

static int add_child(struct aiNode *parent, struct aiNode *child)
{
    if (!child) return -1;
    struct aiNode **c = realloc(parent->mChildren, (parent->mNumChildren + 1) * sizeof *c);
    if (!c) {
        views_node_free(child);
        return -1;
    }
    parent->mChildren = c;
    c[parent->mNumChildren++] = child;
    return 0;
}

static int attach_mesh(struct aiNode *n, int mesh)
{
    if (mesh < 0) return -1;
    unsigned *m = realloc(n->mMeshes, (n->mNumMeshes + 1) * sizeof *m);
    if (!m) return -1;
    n->mMeshes = m;
    m[n->mNumMeshes++] = (unsigned)mesh;
    return 0;
}

static void set_transform(struct aiNode *n, const double R[9], const double p[3])
{
    struct aiMatrix4x4 *M = &n->mTransformation;
    float *row[3] = {&M->a1, &M->b1, &M->c1};
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j)
            row[i][j] = (float)R[i + 3 * j];
        row[i][3] = (float)p[i];
    }
}

/* Bones, wrap surfaces and axes of body b under its node. */
static int body_node(const tlbf_scene *sc, builder *bl, int b, double axis_len, struct aiNode *root)
{
    const tlbf_model_desc *d = tlbf_system_desc(sc->sys);
    struct aiNode *n = node(d->bodies[b].name, root);
    if (add_child(root, n)) return -1;
    set_transform(n, sc->frames[0].body_pose[b].R, sc->frames[0].body_pose[b].p);
    char name[512];
    for (int k = 0; k < sc->n_bones; ++k) {
        if (sc->bones[k].body != b) continue;
        snprintf(name, sizeof name, "%s.bone%d", d->bodies[b].name, k);
        struct aiNode *c = node(name, n);
        if (add_child(n, c) || attach_mesh(c, mesh_from(bl, name, &sc->bones[k].mesh, MAT_BONE)))
            return -1;
    }
    for (int w = 0; w < d->n_wrap_objects; ++w) {
        const tlbf_wrap_object_desc *wo = &d->wrap_objects[w];
        if (wo->body != b || !wo->active) continue;
        tlbf_mesh m;
        tlbf_error err = {0};
        if (tlbf_scene_wrap_mesh(wo, &m, &err)) return -1;
        snprintf(name, sizeof name, "%s.wrap.%s", d->bodies[b].name, wo->name);
        struct aiNode *c = node(name, n);
        double R[9];
        tlbf_rotation_from_xyz(wo->frame.rotation_xyz, R);
        int rc = add_child(n, c);
        if (!rc) set_transform(c, R, wo->frame.translation);
        if (!rc) rc = attach_mesh(c, mesh_from(bl, name, &m, MAT_WRAP));
        tlbf_mesh_free(&m);
        if (rc) return -1;
    }
    snprintf(name, sizeof name, "%s.axes", d->bodies[b].name);
    struct aiMesh *m;
    int id = new_mesh(bl, name, 6, 3, 2, MAT_AXES, &m);
    if (id < 0) return -1;
    m->mColors[0] = calloc(6, sizeof *m->mColors[0]);
    if (!m->mColors[0]) return -1;
    for (int a = 0; a < 3; ++a) {
        float *v = &m->mVertices[2 * a + 1].x;
        v[a] = (float)axis_len;
        m->mFaces[a].mIndices[0] = 2u * a, m->mFaces[a].mIndices[1] = 2u * a + 1;
        for (int e = 0; e < 2; ++e)
            m->mColors[0][2 * a + e] = (struct aiColor4D){a == 0, a == 1, a == 2, 1.0f};
    }
    struct aiNode *c = node(name, n);
    return add_child(n, c) || attach_mesh(c, id);
}

/* Muscle lines and path points of frame f under parent. */
/* Muscle lines and path points of frame f under parent: one mesh per muscle
 * for a single frame (named as the muscle), one mesh per frame for a motion
 * (assimp's glTF writer grows its buffer per accessor, so thousands of
 * small meshes would take minutes). */
static int frame_lines(const tlbf_scene *sc, builder *bl, int f, const char *suffix,
                       struct aiNode *parent)
{
    const tlbf_scene_frame *fr = &sc->frames[f];
    char name[512];
    float *rgb = malloc(3 * ((size_t)sc->n_muscles + 1) * sizeof *rgb);
    if (!rgb) return -1;
    for (int i = 0; i < sc->n_muscles; ++i)
        tlbf_scene_muscle_color(fr->value[i], sc->value_max, rgb + 3 * i);
    int rc = 0;
    if (suffix[0]) {
        snprintf(name, sizeof name, "muscles%s", suffix);
        struct aiNode *c = node(name, parent);
        rc = add_child(parent, c) ||
            attach_mesh(c, line_mesh(bl, name, sc->n_muscles, fr->poly_start, fr->poly, rgb));
    }
    for (int i = 0; !suffix[0] && !rc && i < sc->n_muscles; ++i) {
        if (fr->poly_start[i + 1] - fr->poly_start[i] < 2) continue;
        snprintf(name, sizeof name, "%s", tlbf_muscle_set_desc(sc->muscles, i)->name);
        const int start[2] = {0, fr->poly_start[i + 1] - fr->poly_start[i]};
        struct aiNode *c = node(name, parent);
        rc = add_child(parent, c) ||
            attach_mesh(
                 c, line_mesh(bl, name, 1, start, fr->poly + 3 * fr->poly_start[i], rgb + 3 * i));
    }
    free(rgb);
    if (rc) return -1;
    int np = 0;
    for (int k = 0; k < sc->n_points; ++k)
        np += isfinite(fr->point[3 * k]);
    if (!np) return 0;
    snprintf(name, sizeof name, "path_points%s", suffix);
    struct aiMesh *m;
    int id = new_mesh(bl, name, (unsigned)np, (unsigned)np, 1, MAT_MARKER, &m);
    if (id < 0) return -1;
    for (int k = 0, v = 0; k < sc->n_points; ++k) {
        const double *x = fr->point + 3 * k;
        if (!isfinite(x[0])) continue;
        m->mVertices[v] = (struct aiVector3D){(float)x[0], (float)x[1], (float)x[2]};
        m->mFaces[v].mIndices[0] = (unsigned)v;
        ++v;
    }
    struct aiNode *c = node(name, parent);
    return add_child(parent, c) || attach_mesh(c, id);
}

static int build_scene(const tlbf_scene *sc, int animate, struct aiScene *out)
{
    builder bl = {0};
    const tlbf_model_desc *d = tlbf_system_desc(sc->sys);
    out->mRootNode = node("tlbf_scene", NULL);
    if (!out->mRootNode) return -1;
    double lo[3], hi[3];
    tlbf_scene_bounds(sc, 0, lo, hi);
    const double size = fmax(hi[0] - lo[0], fmax(hi[1] - lo[1], hi[2] - lo[2]));
    int rc = 0;
    for (int b = 0; !rc && b < d->n_bodies; ++b)
        rc = body_node(sc, &bl, b, 0.04 * size, out->mRootNode);
    struct aiNode *muscles = node("muscles", out->mRootNode);
    if (!rc) rc = add_child(out->mRootNode, muscles);
    for (int f = 0; !rc && f < (animate ? sc->n_frames : 1); ++f) {
        char name[64] = "", suffix[32] = "";
        struct aiNode *parent = muscles;
        if (animate) {
            snprintf(name, sizeof name, "frame%d", f);
            snprintf(suffix, sizeof suffix, "@%d", f);
            parent = node(name, muscles);
            if ((rc = add_child(muscles, parent))) break;
            if (f > 0)
                parent->mTransformation.a1 = parent->mTransformation.b2 =
                    parent->mTransformation.c3 = 0.0f; /* hidden until its time */
        }
        rc = frame_lines(sc, &bl, f, suffix, parent);
    }
    out->mMeshes = bl.meshes;
    out->mNumMeshes = bl.n_meshes;
    out->mMaterials = calloc(N_MATERIALS, sizeof *out->mMaterials);
    if (!out->mMaterials) return -1;
    static const float colors[N_MATERIALS][4] = {{0.89f, 0.85f, 0.76f, 1.0f},
                                                 {0.35f, 0.60f, 0.90f, 0.35f},
                                                 {1.0f, 1.0f, 1.0f, 1.0f},
                                                 {0.15f, 0.15f, 0.95f, 1.0f},
                                                 {1.0f, 1.0f, 1.0f, 1.0f}};
    static const char *const names[N_MATERIALS] = {"bone", "wrap_surface", "muscle", "path_point",
                                                   "axes"};
    out->mNumMaterials = N_MATERIALS;
    for (int k = 0; k < N_MATERIALS; ++k)
        if (!(out->mMaterials[k] = material(names[k], colors[k]))) rc = -1;
    if (!rc && animate) rc = views_build_animation(sc, out);
    return rc || bl.failed ? -1 : 0;
}

static const char *format_of(const char *path, int *gltf)
{
    const char *dot = strrchr(path, '.');
    *gltf = 0;
    if (!dot) return NULL;
    if (!strcmp(dot, ".gltf")) return *gltf = 1, "gltf2";
    if (!strcmp(dot, ".glb")) return *gltf = 2, "glb2";
    if (!strcmp(dot, ".obj")) return "obj";
    if (!strcmp(dot, ".ply")) return "ply";
    return NULL;
}

int tlbf_scene_export(const tlbf_scene *sc, const char *path, tlbf_error *err)
{
    int gltf;
    const char *format = format_of(path, &gltf);
    if (!format)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: unknown scene format (give .gltf, .glb, .obj or .ply)", path);
    if (sc->n_frames < 1)
        return tlbf_error_set(err, TLBF_EINVAL, "%s: the scene has no frame to export", path);
    FILE *probe = fopen(path, "wb");
    if (!probe) return tlbf_error_set(err, TLBF_EIO, "%s: cannot write: %s", path, strerror(errno));
    fclose(probe);
    struct aiScene *s = calloc(1, sizeof *s);
    if (!s) return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", path);
    int rc = build_scene(sc, gltf && sc->n_frames > 1, s) ? TLBF_ENOMEM : 0;
    if (rc) tlbf_error_set(err, rc, "%s: out of memory building the scene", path);
    if (!rc && aiExportScene(s, format, path, 0) != aiReturn_SUCCESS)
        rc = tlbf_error_set(err, TLBF_EIO, "%s: assimp could not write it: %s", path,
                            aiGetErrorString());
    views_scene_free(s);
    if (!rc && gltf) rc = views_patch_gltf(sc, path, gltf == 2, err);
    return rc;
}
