/* export_gltf.c - the glTF side of the export: the motion as an assimp
 * animation, the body poses rewritten in double precision after assimp wrote
 * the file (assimp's aiMatrix4x4 is single precision), and freeing the
 * hand-built aiScene (docs/views.md). */
#include <jansson.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "views_internal.h"

void views_node_free(struct aiNode *n)
{
    if (!n) return;
    for (unsigned k = 0; k < n->mNumChildren; ++k)
        views_node_free(n->mChildren[k]);
    free(n->mChildren);
    free(n->mMeshes);
    free(n);
}

void views_scene_free(struct aiScene *s)
{
    if (!s) return;
    views_node_free(s->mRootNode);
    for (unsigned k = 0; k < s->mNumMeshes; ++k) {
        struct aiMesh *m = s->mMeshes[k];
        if (!m) continue;
        free(m->mVertices);
        free(m->mColors[0]);
        if (m->mFaces) free(m->mFaces[0].mIndices);
        free(m->mFaces);
        free(m);
    }
    free(s->mMeshes);
    for (unsigned k = 0; s->mMaterials && k < s->mNumMaterials; ++k) {
        struct aiMaterial *m = s->mMaterials[k];
        if (!m) continue;
        for (unsigned p = 0; p < m->mNumProperties; ++p) {
            free(m->mProperties[p]->mData);
            free(m->mProperties[p]);
        }
        free(m->mProperties);
        free(m);
    }
    free(s->mMaterials);
    for (unsigned a = 0; a < s->mNumAnimations; ++a) {
        struct aiAnimation *an = s->mAnimations[a];
        for (unsigned c = 0; an && c < an->mNumChannels; ++c) {
            struct aiNodeAnim *ch = an->mChannels[c];
            if (!ch) continue;
            free(ch->mPositionKeys);
            free(ch->mRotationKeys);
            free(ch->mScalingKeys);
            free(ch);
        }
        if (an) free(an->mChannels);
        free(an);
    }
    free(s->mAnimations);
    free(s);
}

void views_quaternion(const double R[9], double q[4])
{
    /* Shepperd's method: the largest of w, x, y, z first, for accuracy */
#define M(i, j) R[(i) + 3 * (j)]
    const double tr = M(0, 0) + M(1, 1) + M(2, 2);
    double x, y, z, w;
    if (tr > M(0, 0) && tr > M(1, 1) && tr > M(2, 2)) {
        const double s = 2.0 * sqrt(1.0 + tr);
        w = 0.25 * s, x = (M(2, 1) - M(1, 2)) / s, y = (M(0, 2) - M(2, 0)) / s;
        z = (M(1, 0) - M(0, 1)) / s;
    } else if (M(0, 0) > M(1, 1) && M(0, 0) > M(2, 2)) {
        const double s = 2.0 * sqrt(fmax(0.0, 1.0 + M(0, 0) - M(1, 1) - M(2, 2)));
        w = (M(2, 1) - M(1, 2)) / s, x = 0.25 * s, y = (M(0, 1) + M(1, 0)) / s;
        z = (M(0, 2) + M(2, 0)) / s;
    } else if (M(1, 1) > M(2, 2)) {
        const double s = 2.0 * sqrt(fmax(0.0, 1.0 + M(1, 1) - M(0, 0) - M(2, 2)));
        w = (M(0, 2) - M(2, 0)) / s, x = (M(0, 1) + M(1, 0)) / s, y = 0.25 * s;
        z = (M(1, 2) + M(2, 1)) / s;
    } else {
        const double s = 2.0 * sqrt(fmax(0.0, 1.0 + M(2, 2) - M(0, 0) - M(1, 1)));
        w = (M(1, 0) - M(0, 1)) / s, x = (M(0, 2) + M(2, 0)) / s, y = (M(1, 2) + M(2, 1)) / s;
        z = 0.25 * s;
    }
#undef M
    const double n = sqrt(x * x + y * y + z * z + w * w);
    q[0] = x / n, q[1] = y / n, q[2] = z / n, q[3] = w / n;
}

static struct aiNodeAnim *channel(const char *name, unsigned n_pos, unsigned n_rot,
                                  unsigned n_scale)
{
    struct aiNodeAnim *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    size_t len = strlen(name);
    if (len >= sizeof c->mNodeName.data) len = sizeof c->mNodeName.data - 1;
    memcpy(c->mNodeName.data, name, len);
    c->mNodeName.length = (ai_uint32)len;
    c->mNumPositionKeys = n_pos, c->mNumRotationKeys = n_rot, c->mNumScalingKeys = n_scale;
    c->mPositionKeys = n_pos ? calloc(n_pos, sizeof *c->mPositionKeys) : NULL;
    c->mRotationKeys = n_rot ? calloc(n_rot, sizeof *c->mRotationKeys) : NULL;
    c->mScalingKeys = n_scale ? calloc(n_scale, sizeof *c->mScalingKeys) : NULL;
    return c;
}

/* Scale keys that show frame f's group at [t_f, t_{f+1}) only. Linear
 * interpolation between keys: the switch takes a microsecond. */
static void visibility_keys(const tlbf_scene *sc, int f, struct aiNodeAnim *c)
{
    const double eps = 1e-6;
    unsigned k = 0;
    const double t0 = sc->frames[0].time;
    struct aiVectorKey *s = c->mScalingKeys;
    const double on = sc->frames[f].time - t0;
    if (f > 0) {
        s[k++] = (struct aiVectorKey){.mTime = 0.0, .mValue = {0, 0, 0}};
        s[k++] = (struct aiVectorKey){.mTime = on - eps, .mValue = {0, 0, 0}};
    }
    s[k++] = (struct aiVectorKey){.mTime = on, .mValue = {1, 1, 1}};
    if (f + 1 < sc->n_frames) {
        const double off = sc->frames[f + 1].time - t0;
        s[k++] = (struct aiVectorKey){.mTime = off - eps, .mValue = {1, 1, 1}};
        s[k++] = (struct aiVectorKey){.mTime = off, .mValue = {0, 0, 0}};
    }
    c->mNumScalingKeys = k;
}

int views_build_animation(const tlbf_scene *sc, struct aiScene *s)
{
    const tlbf_model_desc *d = tlbf_system_desc(sc->sys);
    const unsigned nf = (unsigned)sc->n_frames, nb = (unsigned)d->n_bodies;
    struct aiAnimation *a = calloc(1, sizeof *a);
    s->mAnimations = calloc(1, sizeof *s->mAnimations);
    if (!a || !s->mAnimations) return free(a), -1;
    s->mAnimations[0] = a;
    s->mNumAnimations = 1;
    memcpy(a->mName.data, "motion", 7);
    a->mName.length = 6;
    a->mTicksPerSecond = 1.0;
    a->mDuration = sc->frames[nf - 1].time - sc->frames[0].time;
    a->mChannels = calloc(nb + nf, sizeof *a->mChannels);
    if (!a->mChannels) return -1;
    for (unsigned b = 0; b < nb; ++b) {
        /* translation and rotation only: each sampler costs assimp a buffer copy */
        struct aiNodeAnim *c = channel(d->bodies[b].name, nf, nf, 0);
        a->mChannels[a->mNumChannels++] = c;
        if (!c || !c->mPositionKeys || !c->mRotationKeys) return -1;
        for (unsigned f = 0; f < nf; ++f) {
            const tlbf_sb_transform *X = &sc->frames[f].body_pose[b];
            double q[4];
            views_quaternion(X->R, q);
            const double t = sc->frames[f].time - sc->frames[0].time;
            c->mPositionKeys[f].mTime = c->mRotationKeys[f].mTime = t;
            c->mPositionKeys[f].mValue =
                (struct aiVector3D){(float)X->p[0], (float)X->p[1], (float)X->p[2]};
            c->mRotationKeys[f].mValue =
                (struct aiQuaternion){(float)q[3], (float)q[0], (float)q[1], (float)q[2]};
        }
    }
    for (unsigned f = 0; f < nf; ++f) {
        char name[32];
        snprintf(name, sizeof name, "frame%u", f);
        struct aiNodeAnim *c = channel(name, 0, 0, 5);
        a->mChannels[a->mNumChannels++] = c;
        if (!c || !c->mScalingKeys) return -1;
        visibility_keys(sc, (int)f, c);
    }
    return 0;
}

/* ------------------------------------------------- double-precision poses */

static json_t *pose_array(const double *v, int n)
{
    json_t *a = json_array();
    for (int k = 0; k < n; ++k)
        json_array_append_new(a, json_real(v[k]));
    return a;
}

static void patch_nodes(const tlbf_scene *sc, json_t *root)
{
    const tlbf_model_desc *d = tlbf_system_desc(sc->sys);
    json_t *nodes = json_object_get(root, "nodes");
    size_t i;
    json_t *n;
    json_array_foreach(nodes, i, n)
    {
        const char *name = json_string_value(json_object_get(n, "name"));
        int f;
        char tail;
        if (name && sscanf(name, "frame%d%c", &f, &tail) == 1) {
            /* an animated node carries no matrix (glTF 2.0 sec. 5.25): its scale instead */
            json_object_del(n, "matrix");
            const double s = f > 0 ? 0.0 : 1.0;
            json_object_set_new(n, "scale", pose_array((const double[]){s, s, s}, 3));
            continue;
        }
        const int b = name ? tlbf_model_find_body(d, name) : -1;
        if (b < 0) continue;
        const tlbf_sb_transform *X = &sc->frames[0].body_pose[b];
        double q[4];
        views_quaternion(X->R, q);
        json_object_del(n, "matrix");
        json_object_set_new(n, "translation", pose_array(X->p, 3));
        json_object_set_new(n, "rotation", pose_array(q, 4));
        json_object_set_new(n, "scale", pose_array((const double[]){1, 1, 1}, 3));
    }
}

static int read_file(const char *path, unsigned char **data, size_t *size, tlbf_error *err)
{
    *data = NULL;
    FILE *f = fopen(path, "rb");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot read back what assimp wrote", path);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    *data = n > 0 ? malloc((size_t)n) : NULL;
    int ok = *data && fread(*data, 1, (size_t)n, f) == (size_t)n;
    fclose(f);
    *size = ok ? (size_t)n : 0;
    return ok ? 0 : tlbf_error_set(err, TLBF_EIO, "%s: cannot read back what assimp wrote", path);
}

static uint32_t u32(const unsigned char *p)
{
    return p[0] | p[1] << 8 | p[2] << 16 | (uint32_t)p[3] << 24;
}

static void put32(unsigned char *p, uint32_t v)
{
    for (int k = 0; k < 4; ++k)
        p[k] = (unsigned char)(v >> (8 * k));
}

/* GLB: a 12-byte header, a JSON chunk, a BIN chunk (glTF 2.0 sec. 4.4). */
static int patch_glb(const tlbf_scene *sc, const char *path, tlbf_error *err)
{
    unsigned char *data = NULL;
    size_t size = 0;
    int rc = read_file(path, &data, &size, err);
    if (rc) return rc;
    if (size < 20 || memcmp(data, "glTF", 4) || u32(data + 16) != 0x4E4F534Au) {
        free(data);
        return tlbf_error_set(err, TLBF_EPARSE, "%s: assimp wrote no GLB JSON chunk", path);
    }
    const size_t jlen = u32(data + 12);
    json_error_t je;
    json_t *root = jlen + 20 <= size ? json_loadb((const char *)data + 20, jlen, 0, &je) : NULL;
    if (!root) {
        free(data);
        return tlbf_error_set(err, TLBF_EPARSE, "%s: cannot parse the GLB JSON chunk", path);
    }
    patch_nodes(sc, root);
    char *js = json_dumps(root, JSON_COMPACT | JSON_REAL_PRECISION(17));
    json_decref(root);
    const size_t rest = size - 20 - jlen, n = js ? strlen(js) : 0, padded = (n + 3) & ~(size_t)3;
    FILE *f = js ? fopen(path, "wb") : NULL;
    unsigned char head[20];
    memcpy(head, "glTF", 4);
    put32(head + 4, 2);
    put32(head + 8, (uint32_t)(20 + padded + rest));
    put32(head + 12, (uint32_t)padded);
    put32(head + 16, 0x4E4F534Au);
    int ok = f && fwrite(head, 1, 20, f) == 20 && fwrite(js, 1, n, f) == n;
    for (size_t k = n; ok && k < padded; ++k)
        ok = fputc(' ', f) != EOF;
    ok = ok && fwrite(data + 20 + jlen, 1, rest, f) == rest;
    if (f && fclose(f)) ok = 0;
    free(js);
    free(data);
    return ok ? 0 : tlbf_error_set(err, TLBF_EIO, "%s: cannot rewrite the poses", path);
}

int views_patch_gltf(const tlbf_scene *sc, const char *path, int binary, tlbf_error *err)
{
    if (binary) return patch_glb(sc, path, err);
    json_error_t je;
    json_t *root = json_load_file(path, 0, &je);
    if (!root)
        return tlbf_error_set(err, TLBF_EPARSE, "%s: cannot parse what assimp wrote: %s", path,
                              je.text);
    patch_nodes(sc, root);
    int rc = json_dump_file(root, path, JSON_INDENT(1) | JSON_REAL_PRECISION(17));
    json_decref(root);
    return rc ? tlbf_error_set(err, TLBF_EIO, "%s: cannot rewrite the poses", path) : 0;
}
