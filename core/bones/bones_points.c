/* bones_points.c - muscle path points against the bones: points inside a
 * bone, attachments given on a mesh snapped to its surface and carried into
 * the model (docs/meshes.md, "Landmarks and attachments"). */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_bones.h"

#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

int tlbf_bones_snap(const tlbf_model_desc *d, const tlbf_bones *bones, int body, const double p[3],
                    double snapped[3], double *distance, tlbf_error *err)
{
    double best = INFINITY;
    for (int k = 0; k < bones->n; ++k) {
        const tlbf_bone *b = &bones->bones[k];
        if (b->body != body || !b->path || b->mesh.n_triangles == 0) continue;
        double x[3], dist;
        int rc = tlbf_mesh_closest_point(&b->mesh, p, x, &dist, NULL, err);
        if (rc) {
            tlbf_error_prefix(err, "%s: ", b->path);
            return rc;
        }
        if (dist < best) {
            best = dist;
            memcpy(snapped, x, sizeof x);
        }
    }
    if (!isfinite(best))
        return tlbf_error_set(err, TLBF_EINVAL, "body '%s' has no mesh found to snap to",
                              body >= 0 && body < d->n_bodies ? d->bodies[body].name : "?");
    *distance = best;
    return TLBF_OK;
}

static int body_has_mesh(const tlbf_bones *bones, int body)
{
    for (int k = 0; k < bones->n; ++k)
        if (bones->bones[k].body == body && bones->bones[k].path &&
            bones->bones[k].mesh.n_triangles > 0)
            return 1;
    return 0;
}

int tlbf_bones_path_points(const tlbf_model_desc *d, const tlbf_bones *bones,
                           tlbf_bone_point **points, int *n_points, tlbf_error *err)
{
    *points = NULL;
    *n_points = 0;
    int total = 0;
    for (int m = 0; m < d->n_muscles; ++m)
        total += d->muscles[m].n_points;
    tlbf_bone_point *out = calloc((size_t)total + 1, sizeof *out);
    if (!out) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory for the path points");
    int n = 0;
    for (int m = 0; m < d->n_muscles; ++m)
        for (int k = 0; k < d->muscles[m].n_points; ++k) {
            const tlbf_path_point_desc *pp = &d->muscles[m].points[k];
            if (pp->type == TLBF_POINT_MOVING || !body_has_mesh(bones, pp->body)) continue;
            tlbf_bone_point *bp = &out[n];
            bp->muscle = m;
            bp->point = k;
            bp->body = pp->body;
            int rc =
                tlbf_bones_snap(d, bones, pp->body, pp->location, bp->closest, &bp->distance, err);
            if (rc) {
                tlbf_error_prefix(err, "muscle '%s' point '%s': ", d->muscles[m].name,
                                  pp->name ? pp->name : "?");
                free(out);
                return rc;
            }
            for (int b = 0; b < bones->n; ++b)
                if (bones->bones[b].body == pp->body && bones->bones[b].path)
                    bp->winding += tlbf_mesh_winding_number(&bones->bones[b].mesh, pp->location);
            /* on the surface (a snapped attachment) is not inside */
            bp->inside = fabs(bp->winding) > 0.5 && bp->distance > 1e-9;
            ++n;
        }
    *points = out;
    *n_points = n;
    return TLBF_OK;
}

/* ------------------------------------------------------- attachments */

typedef struct attach_ctx {
    const tlbf_model_desc *d;
    const tlbf_bones *bones;
    const char *path;
    const tlbf_mesh_landmark *lm;
    int n_lm;
    tlbf_error *err;
} attach_ctx;

static int which_point(const attach_ctx *c, size_t k, const tlbf_muscle_desc *mu, const char *name)
{
    if (!strcmp(name, "origin") && mu->n_points > 0) return 0;
    if (!strcmp(name, "insertion") && mu->n_points > 0) return mu->n_points - 1;
    for (int i = 0; i < mu->n_points; ++i)
        if (mu->points[i].name && !strcmp(mu->points[i].name, name)) return i;
    return tlbf_error_set(c->err, TLBF_EINVAL,
                          "%s: attachments[%zu]: muscle '%s' has no point '%s' (origin, "
                          "insertion or a point's name)",
                          c->path, k, mu->name, name);
}

static int given_location(const attach_ctx *c, size_t k, const json_t *e, double out[3])
{
    const json_t *loc = json_object_get(e, "location"), *lmk = json_object_get(e, "landmark");
    if (!!loc == !!lmk)
        return tlbf_error_set(c->err, TLBF_EPARSE,
                              "%s: attachments[%zu]: give one of \"location\" [x, y, z] and "
                              "\"landmark\" NAME",
                              c->path, k);
    if (lmk) {
        const char *name = json_string_value(lmk);
        for (int i = 0; name && i < c->n_lm; ++i)
            if (!strcmp(c->lm[i].name, name)) {
                memcpy(out, c->lm[i].point, 3 * sizeof *out);
                return TLBF_OK;
            }
        return tlbf_error_set(c->err, TLBF_EINVAL,
                              "%s: attachments[%zu]: no landmark '%s' in the file's \"landmarks\"",
                              c->path, k, name ? name : "(not a string)");
    }
    for (size_t i = 0; i < 3; ++i) {
        const json_t *x =
            json_is_array(loc) && json_array_size(loc) == 3 ? json_array_get(loc, i) : NULL;
        if (!json_is_number(x) || !isfinite(json_number_value(x)))
            return tlbf_error_set(c->err, TLBF_EPARSE,
                                  "%s: attachments[%zu]: \"location\" must be three finite numbers",
                                  c->path, k);
        out[i] = json_number_value(x);
    }
    return TLBF_OK;
}

static int one_attachment(const attach_ctx *c, size_t k, const json_t *e, tlbf_bone_attachment *a)
{
    const char *muscle = json_string_value(json_object_get(e, "muscle"));
    const char *point = json_string_value(json_object_get(e, "point"));
    if (!muscle || !point)
        return tlbf_error_set(c->err, TLBF_EPARSE,
                              "%s: attachments[%zu]: needs \"muscle\" and \"point\" strings",
                              c->path, k);
    a->muscle = tlbf_model_find_muscle(c->d, muscle);
    if (a->muscle < 0)
        return tlbf_error_set(c->err, TLBF_EINVAL, "%s: attachments[%zu]: no muscle '%s'", c->path,
                              k, muscle);
    const tlbf_muscle_desc *mu = &c->d->muscles[a->muscle];
    a->point = which_point(c, k, mu, point);
    if (a->point < 0) return a->point;
    if (mu->points[a->point].type == TLBF_POINT_MOVING)
        return tlbf_error_set(c->err, TLBF_EINVAL,
                              "%s: attachments[%zu]: point '%s' of muscle '%s' is a moving point "
                              "(its location is a function of a coordinate)",
                              c->path, k, point, muscle);
    a->body = mu->points[a->point].body;
    const json_t *body = json_object_get(e, "body");
    if (body) {
        const char *name = json_string_value(body);
        a->body = name ? tlbf_model_find_body(c->d, name) : -1;
        if (a->body < 0)
            return tlbf_error_set(c->err, TLBF_EINVAL, "%s: attachments[%zu]: no body '%s'",
                                  c->path, k, name ? name : "(not a string)");
    }
    int rc = given_location(c, k, e, a->given);
    if (rc) return rc;
    rc = tlbf_bones_snap(c->d, c->bones, a->body, a->given, a->snapped, &a->moved, c->err);
    if (rc) tlbf_error_prefix(c->err, "%s: attachments[%zu] (%s %s): ", c->path, k, muscle, point);
    return rc;
}

int tlbf_bones_attach(tlbf_model_desc *d, const tlbf_bones *bones, const char *path,
                      tlbf_bone_attachment **placed, int *n_placed, tlbf_error *err)
{
    *placed = NULL;
    *n_placed = 0;
    int rc = tlbf_check_input_file(path, "attachments file", err);
    if (rc) return rc;
    json_error_t je;
    json_t *root = json_load_file(path, JSON_REJECT_DUPLICATES, &je);
    if (!root)
        return tlbf_error_set(err, TLBF_EPARSE, "%s:%d: not valid JSON: %s", path, je.line,
                              je.text);
    const json_t *arr = json_object_get(root, "attachments");
    attach_ctx c = {d, bones, path, NULL, 0, err};
    tlbf_mesh_landmark *lm = NULL;
    if (!json_is_array(arr))
        rc = tlbf_error_set(err, TLBF_EPARSE, "%s: no \"attachments\" array", path);
    else if (json_object_get(root, "landmarks"))
        rc = tlbf_mesh_landmarks_read(path, &lm, &c.n_lm, err);
    c.lm = lm;
    const size_t n = rc ? 0 : json_array_size(arr);
    tlbf_bone_attachment *a = calloc(n + 1, sizeof *a);
    if (!rc && !a) rc = tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", path);
    for (size_t k = 0; rc == TLBF_OK && k < n; ++k)
        rc = one_attachment(&c, k, json_array_get(arr, k), &a[k]);
    json_decref(root);
    tlbf_mesh_landmarks_free(lm, c.n_lm);
    if (rc) {
        free(a);
        return rc;
    }
    for (size_t k = 0; k < n; ++k) {
        tlbf_path_point_desc *pp = &d->muscles[a[k].muscle].points[a[k].point];
        pp->body = a[k].body;
        memcpy(pp->location, a[k].snapped, sizeof pp->location);
    }
    *placed = a;
    *n_placed = (int)n;
    return TLBF_OK;
}
