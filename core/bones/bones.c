/* bones.c - a model's bone meshes found, read and placed in their bodies'
 * frames; body inertia against the meshes' (docs/meshes.md). */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_bones.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static int is_file(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

/* dir + "/" + name, malloc'd ("" dir: name itself). */
static char *join(const char *dir, const char *name)
{
    const size_t nd = strlen(dir), nn = strlen(name);
    char *s = malloc(nd + nn + 2);
    if (!s) return NULL;
    if (nd == 0) {
        memcpy(s, name, nn + 1);
        return s;
    }
    memcpy(s, dir, nd);
    size_t k = nd;
    if (dir[nd - 1] != '/') s[k++] = '/';
    memcpy(s + k, name, nn + 1);
    return s;
}

/* The folders searched, in order: the model's folder, its Geometry/, dirs.
 * *n_out entries of out[] are malloc'd. */
static int search_folders(const tlbf_model_desc *d, const char *const *dirs, int n_dirs,
                          char ***out, int *n_out)
{
    char **f = calloc((size_t)n_dirs + 2, sizeof *f);
    if (!f) return TLBF_ENOMEM;
    int n = 0;
    if (d->source && d->source[0]) {
        const char *slash = strrchr(d->source, '/');
        const size_t len = slash ? (size_t)(slash - d->source) : 0;
        char *model_dir = malloc(len + 2);
        if (!model_dir) goto oom;
        if (slash && len == 0)
            strcpy(model_dir, "/");
        else if (slash) {
            memcpy(model_dir, d->source, len);
            model_dir[len] = '\0';
        } else
            strcpy(model_dir, ".");
        f[n++] = model_dir;
        if (!(f[n] = join(model_dir, "Geometry"))) goto oom;
        ++n;
    }
    for (int k = 0; k < n_dirs; ++k) {
        if (!(f[n] = tlbf_strdup(dirs[k]))) goto oom;
        ++n;
    }
    *out = f;
    *n_out = n;
    return TLBF_OK;
oom:
    for (int k = 0; k < n; ++k)
        free(f[k]);
    free(f);
    return TLBF_ENOMEM;
}

static void free_folders(char **f, int n)
{
    for (int k = 0; k < n; ++k)
        free(f[k]);
    free(f);
}

/* The first folder holding `name`: *found malloc'd or NULL. */
static int first_in(char **folders, int n, const char *name, char **found)
{
    *found = NULL;
    for (int k = 0; k < n; ++k) {
        char *p = join(folders[k], name);
        if (!p) return TLBF_ENOMEM;
        if (is_file(p)) {
            *found = p;
            return TLBF_OK;
        }
        free(p);
    }
    return TLBF_OK;
}

/* The twins tried, in order, when the name itself is nowhere. */
static const char *const twin_extensions[] = {".vtp", ".stl", ".obj", ".ply"};

static int find_twin(char **folders, int n, const char *file, char **found)
{
    *found = NULL;
    const char *base = strrchr(file, '/');
    base = base ? base + 1 : file;
    const char *dot = strrchr(base, '.');
    const size_t stem = dot ? (size_t)(dot - file) : strlen(file);
    char *name = malloc(stem + 8);
    if (!name) return TLBF_ENOMEM;
    memcpy(name, file, stem);
    int rc = TLBF_OK;
    for (size_t e = 0; !*found && rc == TLBF_OK && e < 4; ++e) {
        if (dot && strcmp(dot, twin_extensions[e]) == 0) continue;
        strcpy(name + stem, twin_extensions[e]);
        rc = first_in(folders, n, name, found);
    }
    free(name);
    return rc;
}

int tlbf_bones_find_file(const tlbf_model_desc *d, const char *file, const char *const *dirs,
                         int n_dirs, char **found, int *twin, tlbf_error *err)
{
    *found = NULL;
    *twin = 0;
    if (!file || !file[0]) return TLBF_OK;
    char **folders = NULL;
    int n = 0, rc;
    if (file[0] == '/') {
        /* an absolute name is looked at where it is (its twin beside it) */
        const char *slash = strrchr(file, '/');
        char *dir = malloc((size_t)(slash - file) + 2);
        folders = malloc(sizeof *folders);
        if (!dir || !folders) {
            free(dir);
            free(folders);
            return tlbf_error_set(err, TLBF_ENOMEM, "out of memory finding '%s'", file);
        }
        memcpy(dir, file, (size_t)(slash - file));
        dir[slash - file] = '\0';
        if (!dir[0]) strcpy(dir, "/");
        folders[0] = dir;
        n = 1;
        rc = is_file(file) ? ((*found = tlbf_strdup(file)) ? TLBF_OK : TLBF_ENOMEM)
                           : find_twin(folders, n, slash + 1, found);
    } else {
        if (search_folders(d, dirs, n_dirs, &folders, &n))
            return tlbf_error_set(err, TLBF_ENOMEM, "out of memory finding '%s'", file);
        rc = first_in(folders, n, file, found);
        if (rc == TLBF_OK && !*found) rc = find_twin(folders, n, file, found);
    }
    if (rc == TLBF_OK && *found) {
        const char *a = strrchr(*found, '.'), *b = strrchr(file, '.');
        *twin = !(a && b && strcmp(a, b) == 0);
    }
    free_folders(folders, n);
    if (rc) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory finding '%s'", file);
    return TLBF_OK;
}

void tlbf_bones_free(tlbf_bones *b)
{
    if (!b) return;
    for (int k = 0; k < b->n && b->bones; ++k) {
        free(b->bones[k].path);
        tlbf_mesh_free(&b->bones[k].mesh);
    }
    free(b->bones);
    memset(b, 0, sizeof *b);
}

/* The folders searched, as a note lists them. */
static void folder_list(const tlbf_model_desc *d, const char *const *dirs, int n_dirs, char *buf,
                        size_t size)
{
    char **f = NULL;
    int n = 0;
    buf[0] = '\0';
    if (search_folders(d, dirs, n_dirs, &f, &n)) return;
    size_t used = 0;
    for (int k = 0; k < n && used < size; ++k)
        used += (size_t)snprintf(buf + used, size - used, "%s%s", k ? ", " : "", f[k]);
    if (n == 0) snprintf(buf, size, "no folder (the model has no file and no --geometry-path)");
    free_folders(f, n);
}

/* v_body = R (scale .* v) + t for every vertex. */
static void place_in_body(const tlbf_mesh_desc *md, tlbf_mesh *m)
{
    double R[9];
    tlbf_rotation_from_xyz(md->offset.rotation_xyz, R);
    for (int v = 0; v < m->n_vertices; ++v) {
        double s[3], *x = m->vertices + 3 * v;
        for (int i = 0; i < 3; ++i)
            s[i] = md->scale[i] * x[i];
        for (int i = 0; i < 3; ++i)
            x[i] = R[i] * s[0] + R[i + 3] * s[1] + R[i + 6] * s[2] + md->offset.translation[i];
    }
}

static const char *body_name(const tlbf_model_desc *d, int body)
{
    return body >= 0 && body < d->n_bodies && d->bodies[body].name ? d->bodies[body].name : "?";
}

static int load_one(const tlbf_model_desc *d, int i, const char *const *dirs, int n_dirs,
                    tlbf_bone *b, tlbf_notes *notes, tlbf_error *err)
{
    const tlbf_mesh_desc *md = &d->meshes[i];
    b->model_mesh = i;
    b->body = md->frame_body;
    int rc = tlbf_bones_find_file(d, md->file, dirs, n_dirs, &b->path, &b->twin, err);
    if (rc) return rc;
    if (!b->path) {
        char where[2048];
        folder_list(d, dirs, n_dirs, where, sizeof where);
        return tlbf_notes_add(notes, "%s: mesh '%s' of body '%s' not found (looked in %s)",
                              d->source && d->source[0] ? d->source : "model", md->file,
                              body_name(d, b->body), where);
    }
    if (b->twin &&
        (rc = tlbf_notes_add(notes, "%s: mesh '%s' of body '%s' not found; using its twin %s",
                             d->source && d->source[0] ? d->source : "model", md->file,
                             body_name(d, b->body), b->path)))
        return rc;
    if ((rc = tlbf_mesh_read(b->path, &b->mesh, err))) {
        tlbf_error_prefix(err, "mesh '%s' of body '%s': ", md->file, body_name(d, b->body));
        return rc;
    }
    place_in_body(md, &b->mesh);
    return TLBF_OK;
}

int tlbf_bones_load(const tlbf_model_desc *d, const char *const *dirs, int n_dirs,
                    tlbf_bones *bones, tlbf_notes *notes, tlbf_error *err)
{
    memset(bones, 0, sizeof *bones);
    if (!d || n_dirs < 0 || (n_dirs > 0 && !dirs))
        return tlbf_error_set(err, TLBF_EINVAL, "bones: no model or bad folder list");
    if (d->n_meshes == 0) return TLBF_OK;
    bones->bones = calloc((size_t)d->n_meshes, sizeof *bones->bones);
    if (!bones->bones) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory for the meshes");
    bones->n = d->n_meshes;
    for (int i = 0; i < d->n_meshes; ++i) {
        int rc = load_one(d, i, dirs, n_dirs, &bones->bones[i], notes, err);
        if (rc == TLBF_ENOMEM && err && !err->message[0])
            tlbf_error_set(err, rc, "out of memory for the notes on the meshes");
        if (rc) {
            tlbf_bones_free(bones);
            return rc;
        }
        bones->n_found += bones->bones[i].path != NULL;
    }
    return TLBF_OK;
}

/* ----------------------------------------------------- inertia check */

/* Add one mesh's mass properties (mass m, centre c, inertia I about c) to
 * an accumulator of mass, first moment and inertia about the body origin. */
static void accumulate(const tlbf_mesh_properties *p, double *mass, double first[3],
                       double about_origin[6])
{
    const double m = p->mass, *c = p->mass_center;
    *mass += m;
    for (int i = 0; i < 3; ++i)
        first[i] += m * c[i];
    /* parallel axes: I_O = I_c + m (|c|^2 1 - c c^T), products with OpenSim's sign */
    about_origin[0] += p->inertia[0] + m * (c[1] * c[1] + c[2] * c[2]);
    about_origin[1] += p->inertia[1] + m * (c[0] * c[0] + c[2] * c[2]);
    about_origin[2] += p->inertia[2] + m * (c[0] * c[0] + c[1] * c[1]);
    about_origin[3] += p->inertia[3] - m * c[0] * c[1];
    about_origin[4] += p->inertia[4] - m * c[0] * c[2];
    about_origin[5] += p->inertia[5] - m * c[1] * c[2];
}

static void finish_check(const tlbf_body_desc *body, double mass, const double first[3],
                         const double I_o[6], tlbf_bone_check *c)
{
    c->mesh_mass = mass;
    double *mc = c->mesh_mass_center;
    for (int i = 0; i < 3; ++i)
        mc[i] = mass > 0 ? first[i] / mass : 0.0;
    c->mesh_inertia[0] = I_o[0] - mass * (mc[1] * mc[1] + mc[2] * mc[2]);
    c->mesh_inertia[1] = I_o[1] - mass * (mc[0] * mc[0] + mc[2] * mc[2]);
    c->mesh_inertia[2] = I_o[2] - mass * (mc[0] * mc[0] + mc[1] * mc[1]);
    c->mesh_inertia[3] = I_o[3] + mass * mc[0] * mc[1];
    c->mesh_inertia[4] = I_o[4] + mass * mc[0] * mc[2];
    c->mesh_inertia[5] = I_o[5] + mass * mc[1] * mc[2];
    c->mass_ratio = mass > 0 ? body->mass / mass : NAN;
    for (int i = 0; i < 3; ++i)
        c->inertia_ratio[i] = c->mesh_inertia[i] > 0 ? body->inertia[i] / c->mesh_inertia[i] : NAN;
    double d2 = 0;
    for (int i = 0; i < 3; ++i)
        d2 += (body->mass_center[i] - mc[i]) * (body->mass_center[i] - mc[i]);
    c->mass_center_distance = sqrt(d2);
}

int tlbf_bones_check_inertia(const tlbf_model_desc *d, const tlbf_bones *bones, double density,
                             tlbf_bone_check **checks, int *n_checks, tlbf_error *err)
{
    *checks = NULL;
    *n_checks = 0;
    if (!(density > 0)) density = TLBF_BONE_DENSITY;
    tlbf_bone_check *out = calloc((size_t)d->n_bodies + 1, sizeof *out);
    if (!out) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory for the inertia check");
    int n = 0;
    for (int body = 0; body < d->n_bodies; ++body) {
        double mass = 0, first[3] = {0, 0, 0}, I_o[6] = {0, 0, 0, 0, 0, 0};
        tlbf_bone_check c;
        memset(&c, 0, sizeof c);
        c.body = body;
        for (int k = 0; k < bones->n; ++k) {
            const tlbf_bone *b = &bones->bones[k];
            if (b->body != body || !b->path) continue;
            tlbf_mesh_properties p;
            int rc = tlbf_mesh_measure_estimate(&b->mesh, density, &p, err);
            if (rc) {
                tlbf_error_prefix(err, "%s: ", b->path);
                free(out);
                return rc;
            }
            c.n_meshes++;
            c.estimate |= !p.mass_valid;
            c.mesh_volume += p.volume;
            accumulate(&p, &mass, first, I_o);
        }
        if (c.n_meshes == 0) continue;
        finish_check(&d->bodies[body], mass, first, I_o, &c);
        out[n++] = c;
    }
    *checks = out;
    *n_checks = n;
    return TLBF_OK;
}
