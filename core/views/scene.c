/* scene.c - the scene of a model: its bones read once, then one frame per
 * state with the body poses and the muscle paths as the path engine computed
 * them (docs/views.md). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "tlbf_bones.h"
#include "tlbf_views.h"

static int file_exists(const char *path)
{
    return access(path, R_OK) == 0;
}

/* A bone file given by body (its vertices already in the body frame). */
static int add_bone(tlbf_scene *sc, int body, const char *file, tlbf_notes *notes, tlbf_error *err)
{
    tlbf_scene_bone b = {.body = body};
    tlbf_error merr = {0};
    if (tlbf_mesh_read(file, &b.mesh, &merr)) {
        if (notes)
            tlbf_notes_add(notes, "bone of body '%s' left out: %s",
                           tlbf_system_desc(sc->sys)->bodies[body].name, merr.message);
        return TLBF_OK;
    }
    b.file = tlbf_strdup(file);
    tlbf_scene_bone *nb = realloc(sc->bones, (size_t)(sc->n_bones + 1) * sizeof *nb);
    if (!b.file || !nb) {
        free(b.file);
        tlbf_mesh_free(&b.mesh);
        if (nb) sc->bones = nb;
        return tlbf_error_set(err, TLBF_ENOMEM, "scene: out of memory reading bones");
    }
    sc->bones = nb;
    sc->bones[sc->n_bones++] = b;
    return TLBF_OK;
}

/* Bodies the model gives no mesh: <geometry_dir>/<body>.<ext>. */
static int add_named_bones(tlbf_scene *sc, const char *dir, tlbf_notes *notes, tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(sc->sys);
    static const char *const ext[] = {"vtp", "stl", "obj", "ply"};
    for (int b = 0; b < d->n_bodies; ++b) {
        int has = 0;
        for (int k = 0; k < sc->n_bones; ++k)
            has |= sc->bones[k].body == b;
        if (has) continue;
        for (int e = 0; e < 4; ++e) {
            char path[4096];
            snprintf(path, sizeof path, "%s/%s.%s", dir, d->bodies[b].name, ext[e]);
            if (!file_exists(path)) continue;
            int rc = add_bone(sc, b, path, notes, err);
            if (rc) return rc;
            break;
        }
    }
    return TLBF_OK;
}

/* The model's meshes, found and placed by core/bones (OpenSim's search:
 * the model's folder, its Geometry/, then geometry_dir); then the extra bones. */
static int read_bones(tlbf_scene *sc, const tlbf_scene_options *opt, tlbf_notes *notes,
                      tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(sc->sys);
    tlbf_bones found = {0};
    const char *dirs[1] = {opt->geometry_dir};
    tlbf_notes bone_notes = {0};
    int rc = tlbf_bones_load(d, dirs, opt->geometry_dir ? 1 : 0, &found, &bone_notes, err);
    for (int k = 0; notes && k < bone_notes.count; ++k)
        tlbf_notes_add(notes, "%s%s", bone_notes.lines[k],
                       strstr(bone_notes.lines[k], "not found") ? " (drawn without it)" : "");
    tlbf_notes_free(&bone_notes);
    for (int k = 0; !rc && k < found.n; ++k) {
        tlbf_bone *b = &found.bones[k];
        if (!b->path || !b->mesh.n_vertices) continue;
        tlbf_scene_bone *nb = realloc(sc->bones, (size_t)(sc->n_bones + 1) * sizeof *nb);
        if (!nb) {
            rc = tlbf_error_set(err, TLBF_ENOMEM, "scene: out of memory reading bones");
            break;
        }
        sc->bones = nb;
        sc->bones[sc->n_bones++] =
            (tlbf_scene_bone){.body = b->body, .file = b->path, .mesh = b->mesh};
        b->path = NULL; /* the scene owns them now */
        memset(&b->mesh, 0, sizeof b->mesh);
    }
    tlbf_bones_free(&found);
    for (int k = 0; !rc && k < opt->n_bones; ++k) {
        const int b = tlbf_model_find_body(d, opt->bone_body[k]);
        if (b < 0)
            return tlbf_error_set(err, TLBF_EINVAL, "bone %s=%s: the model has no body '%s'",
                                  opt->bone_body[k], opt->bone_file[k], opt->bone_body[k]);
        if (!file_exists(opt->bone_file[k]))
            return tlbf_error_set(err, TLBF_EIO, "bone %s=%s: cannot read %s", opt->bone_body[k],
                                  opt->bone_file[k], opt->bone_file[k]);
        rc = add_bone(sc, b, opt->bone_file[k], notes, err);
    }
    if (!rc && opt->geometry_dir) rc = add_named_bones(sc, opt->geometry_dir, notes, err);
    return rc;
}

int tlbf_scene_create(const tlbf_system *sys, const tlbf_scene_options *opt, tlbf_scene **scene,
                      tlbf_notes *notes, tlbf_error *err)
{
    static const tlbf_scene_options defaults = {0};
    if (!opt) opt = &defaults;
    *scene = NULL;
    tlbf_scene *sc = calloc(1, sizeof *sc);
    if (!sc) return tlbf_error_set(err, TLBF_ENOMEM, "scene: out of memory");
    sc->sys = sys;
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    sc->n_bodies = d->n_bodies;
    int rc = tlbf_muscle_set_create(sys, TLBF_PATHS_ANALYTIC, &sc->muscles, err);
    if (!rc) {
        sc->n_muscles = tlbf_muscle_set_count(sc->muscles);
        sc->n_independent = tlbf_muscle_set_n_independent(sc->muscles);
        for (int i = 0; i < sc->n_muscles; ++i)
            sc->n_points += tlbf_muscle_set_desc(sc->muscles, i)->n_points;
        if (sc->n_muscles)
            rc = tlbf_muscle_set_arc_samples(
                sc->muscles, opt->arc_samples > 0 ? opt->arc_samples : TLBF_SCENE_ARC_SAMPLES, err);
    }
    if (!rc && !opt->no_meshes) rc = read_bones(sc, opt, notes, err);
    if (rc) {
        tlbf_scene_free(sc);
        return rc;
    }
    *scene = sc;
    return TLBF_OK;
}

static void frame_free(tlbf_scene_frame *f)
{
    free(f->body_pose);
    free(f->length);
    free(f->value);
    free(f->poly_start);
    free(f->poly);
    free(f->point);
    free(f->moment_arm);
}

void tlbf_scene_free(tlbf_scene *sc)
{
    if (!sc) return;
    for (int k = 0; k < sc->n_bones; ++k) {
        free(sc->bones[k].file);
        tlbf_mesh_free(&sc->bones[k].mesh);
    }
    free(sc->bones);
    for (int f = 0; f < sc->n_frames; ++f)
        frame_free(&sc->frames[f]);
    free(sc->frames);
    free(sc->value_label);
    tlbf_muscle_set_free(sc->muscles);
    free(sc);
}

/* Ground positions of every listed path point (NaN where a conditional
 * point is out of its range: OpenSim draws none there). */
static int path_points(tlbf_scene *sc, tlbf_state *st, tlbf_scene_frame *f, const double *qd,
                       tlbf_error *err)
{
    int k = 0;
    for (int i = 0; i < sc->n_muscles; ++i) {
        const tlbf_muscle_desc *m = tlbf_muscle_set_desc(sc->muscles, i);
        for (int j = 0; j < m->n_points; ++j, ++k) {
            const tlbf_path_point_desc *p = &m->points[j];
            double loc[3] = {p->location[0], p->location[1], p->location[2]};
            if (p->type == TLBF_POINT_CONDITIONAL) {
                const double q = qd[p->coordinate];
                if (q < p->range[0] || q > p->range[1]) {
                    f->point[3 * k] = f->point[3 * k + 1] = f->point[3 * k + 2] = NAN;
                    continue;
                }
            } else if (p->type == TLBF_POINT_MOVING) {
                for (int c = 0; c < 3; ++c) { /* as the path engine does (muscle_paths.c) */
                    const double x = p->moving_coordinate[c] >= 0 ? qd[p->moving_coordinate[c]] : 0;
                    loc[c] = tlbf_function_value(&p->moving_function[c], &x);
                }
            }
            int rc = tlbf_station_position(sc->sys, st, p->body, loc, f->point + 3 * k, err);
            if (rc) return rc;
        }
    }
    return TLBF_OK;
}

static int fill_paths(tlbf_scene *sc, tlbf_scene_frame *f, tlbf_error *err)
{
    int total = 0;
    f->poly_start[0] = 0;
    for (int i = 0; i < sc->n_muscles; ++i) {
        int n = 0;
        tlbf_muscle_path_polyline(sc->muscles, i, &n);
        if (!tlbf_muscle_path_solved(sc->muscles, i)) n = 0;
        total += n;
        f->poly_start[i + 1] = total;
    }
    f->poly = malloc(3 * (size_t)(total ? total : 1) * sizeof *f->poly);
    if (!f->poly) return tlbf_error_set(err, TLBF_ENOMEM, "scene: out of memory for paths");
    for (int i = 0; i < sc->n_muscles; ++i) {
        int n = 0;
        const double *p = tlbf_muscle_path_polyline(sc->muscles, i, &n);
        n = f->poly_start[i + 1] - f->poly_start[i];
        if (n) memcpy(f->poly + 3 * (size_t)f->poly_start[i], p, 3 * (size_t)n * sizeof *p);
    }
    return TLBF_OK;
}

static int frame_alloc(tlbf_scene *sc, tlbf_scene_frame *f, tlbf_error *err)
{
    const size_t r = (size_t)sc->n_muscles;
    f->body_pose = calloc((size_t)sc->n_bodies, sizeof *f->body_pose);
    f->length = calloc(r + 1, sizeof *f->length);
    f->value = calloc(r + 1, sizeof *f->value);
    f->poly_start = calloc(r + 1, sizeof *f->poly_start);
    f->point = calloc(3 * (size_t)sc->n_points + 1, sizeof *f->point);
    f->moment_arm = calloc(r * (size_t)sc->n_independent + 1, sizeof *f->moment_arm);
    if (!f->body_pose || !f->length || !f->value || !f->poly_start || !f->point || !f->moment_arm)
        return tlbf_error_set(err, TLBF_ENOMEM, "scene: out of memory for a frame");
    return TLBF_OK;
}

int tlbf_scene_add_state(tlbf_scene *sc, tlbf_state *st, const double *values, tlbf_error *err)
{
    if (sc->n_frames == sc->cap_frames) {
        const int cap = sc->cap_frames ? 2 * sc->cap_frames : 8;
        tlbf_scene_frame *nf = realloc(sc->frames, (size_t)cap * sizeof *nf);
        if (!nf) return tlbf_error_set(err, TLBF_ENOMEM, "scene: out of memory for frames");
        sc->frames = nf;
        sc->cap_frames = cap;
    }
    tlbf_scene_frame *f = &sc->frames[sc->n_frames];
    memset(f, 0, sizeof *f);
    int rc = frame_alloc(sc, f, err);
    const tlbf_model_desc *d = tlbf_system_desc(sc->sys);
    double *qd = rc ? NULL : calloc((size_t)d->n_coords + 1, sizeof *qd);
    if (!rc && !qd) rc = tlbf_error_set(err, TLBF_ENOMEM, "scene: out of memory");
    if (!rc) rc = tlbf_state_desc_q(sc->sys, st, qd, NULL);
    f->time = tlbf_state_get_time(sc->sys, st);
    for (int b = 0; !rc && b < sc->n_bodies; ++b)
        rc = tlbf_body_pose(sc->sys, st, b, &f->body_pose[b], err);
    if (!rc && sc->n_muscles) {
        tlbf_error perr = {0};
        rc = tlbf_muscle_moment_arms(sc->muscles, st, f->length, f->moment_arm, &perr);
        /* a path the engine could not solve is drawn without: the others stand */
        int unsolved = 0;
        for (int i = 0; rc && i < sc->n_muscles; ++i)
            unsolved += !tlbf_muscle_path_solved(sc->muscles, i);
        if (rc && unsolved) {
            if (!sc->n_unsolved)
                snprintf(sc->unsolved_message, sizeof sc->unsolved_message, "t = %g s: %s", f->time,
                         perr.message);
            sc->n_unsolved += unsolved;
            rc = 0;
        } else if (rc) {
            *err = perr;
        }
    }
    if (!rc) rc = fill_paths(sc, f, err);
    if (!rc) rc = path_points(sc, st, f, qd, err);
    free(qd);
    if (rc) {
        frame_free(f);
        return rc;
    }
    for (int i = 0; i < sc->n_muscles; ++i) {
        f->value[i] = values ? values[i] : NAN;
        if (isfinite(f->value[i]) && f->value[i] > sc->value_max) sc->value_max = f->value[i];
    }
    ++sc->n_frames;
    return TLBF_OK;
}

double tlbf_scene_polyline_length(const tlbf_scene *sc, int f, int muscle)
{
    if (f < 0 || f >= sc->n_frames || muscle < 0 || muscle >= sc->n_muscles) return NAN;
    const tlbf_scene_frame *fr = &sc->frames[f];
    double len = 0;
    for (int k = fr->poly_start[muscle] + 1; k < fr->poly_start[muscle + 1]; ++k) {
        const double *a = fr->poly + 3 * (k - 1), *b = fr->poly + 3 * k;
        len += sqrt((b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1]) +
                    (b[2] - a[2]) * (b[2] - a[2]));
    }
    return len;
}
