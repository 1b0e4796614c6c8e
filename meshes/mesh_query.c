/* mesh_query.c - points against a bone surface: the closest surface point
 * (Ericson, "Real-Time Collision Detection" 5.1.5), the generalized winding
 * number (inside or outside, robust to small holes), regions of a mesh
 * (box, ball, near landmarks) and landmark files (docs/meshes.md). Written
 * here: assimp and GSL offer no such queries, and a spatial index is not
 * needed for the few points a model has. */
#define _POSIX_C_SOURCE 200809L
#include "mesh_internal.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* The point of triangle abc closest to p. */
static void closest_on_triangle(const double p[3], const double a[3], const double b[3],
                                const double c[3], double out[3])
{
    double ab[3], ac[3], ap[3], bp[3], cp[3];
    for (int i = 0; i < 3; ++i) {
        ab[i] = b[i] - a[i];
        ac[i] = c[i] - a[i];
        ap[i] = p[i] - a[i];
        bp[i] = p[i] - b[i];
        cp[i] = p[i] - c[i];
    }
    const double d1 = dot3(ab, ap), d2 = dot3(ac, ap);
    if (d1 <= 0 && d2 <= 0) {
        memcpy(out, a, 3 * sizeof *out);
        return;
    }
    const double d3 = dot3(ab, bp), d4 = dot3(ac, bp);
    if (d3 >= 0 && d4 <= d3) {
        memcpy(out, b, 3 * sizeof *out);
        return;
    }
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        const double v = d1 / (d1 - d3);
        for (int i = 0; i < 3; ++i)
            out[i] = a[i] + v * ab[i];
        return;
    }
    const double d5 = dot3(ab, cp), d6 = dot3(ac, cp);
    if (d6 >= 0 && d5 <= d6) {
        memcpy(out, c, 3 * sizeof *out);
        return;
    }
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        const double w = d2 / (d2 - d6);
        for (int i = 0; i < 3; ++i)
            out[i] = a[i] + w * ac[i];
        return;
    }
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        for (int i = 0; i < 3; ++i)
            out[i] = b[i] + w * (c[i] - b[i]);
        return;
    }
    const double denom = va + vb + vc;
    const double v = denom != 0 ? vb / denom : 0, w = denom != 0 ? vc / denom : 0;
    for (int i = 0; i < 3; ++i)
        out[i] = a[i] + ab[i] * v + ac[i] * w;
}

/* The point of segment ab closest to p. */
static void closest_on_segment(const double p[3], const double a[3], const double b[3],
                               double out[3])
{
    double ab[3], ap[3];
    for (int i = 0; i < 3; ++i) {
        ab[i] = b[i] - a[i];
        ap[i] = p[i] - a[i];
    }
    const double l2 = dot3(ab, ab);
    double t = l2 > 0 ? dot3(ap, ab) / l2 : 0.0;
    t = t < 0 ? 0 : (t > 1 ? 1 : t);
    for (int i = 0; i < 3; ++i)
        out[i] = a[i] + t * ab[i];
}

static double distance2(const double x[3], const double p[3])
{
    return (x[0] - p[0]) * (x[0] - p[0]) + (x[1] - p[1]) * (x[1] - p[1]) +
           (x[2] - p[2]) * (x[2] - p[2]);
}

/* The region test above misjudges nearly degenerate (sliver) triangles by
 * rounding; the closest point is either inside the triangle or on an edge,
 * so the nearest of its answer and the three edges' is the closest point
 * (fuzz_mesh found a triangle with two equal corners answered 7e-4 beyond
 * its third: the region test divides 0 by 0 there). */
static void closest_on_triangle_robust(const double p[3], const double a[3], const double b[3],
                                       const double c[3], double out[3])
{
    closest_on_triangle(p, a, b, c, out);
    double best = distance2(out, p), e[3];
    if (!(best < INFINITY)) best = INFINITY; /* 0/0 on a triangle with two equal corners */
    const double *ends[3][2] = {{a, b}, {b, c}, {c, a}};
    for (int k = 0; k < 3; ++k) {
        closest_on_segment(p, ends[k][0], ends[k][1], e);
        const double d = distance2(e, p);
        if (d < best) {
            best = d;
            memcpy(out, e, 3 * sizeof *out);
        }
    }
}

int tlbf_mesh_closest_point(const tlbf_mesh *m, const double p[3], double closest[3],
                            double *distance, int *triangle, tlbf_error *err)
{
    if (!m || m->n_triangles <= 0 || !m->vertices || !m->triangles)
        return tlbf_error_set(err, TLBF_EINVAL, "closest point: the mesh has no triangles");
    if (!tlbf_all_finite(p, 3))
        return tlbf_error_set(err, TLBF_EINVAL, "closest point: the point is not finite");
    double best = INFINITY, best_x[3] = {0, 0, 0};
    int best_t = -1;
    for (int t = 0; t < m->n_triangles; ++t) {
        const int *v = m->triangles + 3 * t;
        if (v[0] < 0 || v[1] < 0 || v[2] < 0 || v[0] >= m->n_vertices || v[1] >= m->n_vertices ||
            v[2] >= m->n_vertices)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "closest point: triangle %d refers to a "
                                  "vertex out of range",
                                  t);
        double x[3];
        closest_on_triangle_robust(p, m->vertices + 3 * v[0], m->vertices + 3 * v[1],
                                   m->vertices + 3 * v[2], x);
        const double d2 = (x[0] - p[0]) * (x[0] - p[0]) + (x[1] - p[1]) * (x[1] - p[1]) +
            (x[2] - p[2]) * (x[2] - p[2]);
        if (d2 < best) {
            best = d2;
            best_t = t;
            memcpy(best_x, x, sizeof best_x);
        }
    }
    if (best_t < 0 || !isfinite(best))
        return tlbf_error_set(err, TLBF_ENUMERIC,
                              "closest point: the mesh has NaN or infinite coordinates");
    if (closest) memcpy(closest, best_x, sizeof best_x);
    if (distance) *distance = sqrt(best);
    if (triangle) *triangle = best_t;
    return TLBF_OK;
}

double tlbf_mesh_winding_number(const tlbf_mesh *m, const double p[3])
{
    double total = 0;
    for (int t = 0; m && t < m->n_triangles; ++t) {
        const int *v = m->triangles + 3 * t;
        if (v[0] < 0 || v[1] < 0 || v[2] < 0 || v[0] >= m->n_vertices || v[1] >= m->n_vertices ||
            v[2] >= m->n_vertices)
            continue;
        double a[3], b[3], c[3];
        for (int i = 0; i < 3; ++i) {
            a[i] = m->vertices[3 * v[0] + i] - p[i];
            b[i] = m->vertices[3 * v[1] + i] - p[i];
            c[i] = m->vertices[3 * v[2] + i] - p[i];
        }
        const double la = sqrt(dot3(a, a)), lb = sqrt(dot3(b, b)), lc = sqrt(dot3(c, c));
        const double det = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
            a[2] * (b[0] * c[1] - b[1] * c[0]);
        const double den = la * lb * lc + dot3(a, b) * lc + dot3(a, c) * lb + dot3(b, c) * la;
        total += 2.0 * atan2(det, den);
    }
    return total / (4.0 * 3.14159265358979323846);
}

/* ------------------------------------------------------------ regions */

/* n comma-separated numbers after `s`; returns the count read or -1. */
static int numbers(const char *s, double *out, int max, const char **end)
{
    int k = 0;
    while (k < max) {
        char *e;
        out[k] = strtod(s, &e);
        if (e == s || !isfinite(out[k])) return -1;
        ++k;
        s = e;
        if (*s != ',') break;
        ++s;
    }
    *end = s;
    return k;
}

static int parse_near(const char *spec, const char *body, const tlbf_mesh_landmark *lm, int n_lm,
                      tlbf_mesh_region *r, tlbf_error *err)
{
    const char *comma = strrchr(body, ',');
    char *e;
    if (!comma || !((r->radius = strtod(comma + 1, &e)) > 0) || *e || !isfinite(r->radius))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "region '%s': near needs NAME[+NAME...],RADIUS with a positive "
                              "radius",
                              spec);
    const char *s = body;
    while (s < comma) {
        const char *plus = memchr(s, '+', (size_t)(comma - s));
        const size_t len = (size_t)((plus ? plus : comma) - s);
        int found = -1;
        for (int k = 0; k < n_lm && found < 0; ++k)
            if (strlen(lm[k].name) == len && !strncmp(lm[k].name, s, len)) found = k;
        if (found < 0) {
            char names[512] = "";
            size_t used = 0;
            for (int k = 0; k < n_lm && used < sizeof names; ++k)
                used += (size_t)snprintf(names + used, sizeof names - used, "%s%s", k ? ", " : "",
                                         lm[k].name);
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "region '%s': no landmark '%.*s' in the landmarks given (%s)",
                                  spec, (int)len, s, n_lm ? names : "none: use --landmarks FILE");
        }
        if (r->n_centers >= 16)
            return tlbf_error_set(err, TLBF_EINVAL, "region '%s': more than 16 landmarks", spec);
        memcpy(r->centers[r->n_centers++], lm[found].point, 3 * sizeof(double));
        s += len + (plus ? 1 : 0);
    }
    if (r->n_centers == 0)
        return tlbf_error_set(err, TLBF_EINVAL, "region '%s': near names no landmark", spec);
    return TLBF_OK;
}

int tlbf_mesh_region_parse(const char *spec, const tlbf_mesh_landmark *lm, int n_lm,
                           tlbf_mesh_region *r, tlbf_error *err)
{
    memset(r, 0, sizeof *r);
    if (!spec) return tlbf_error_set(err, TLBF_EINVAL, "region: none given");
    if (!strcmp(spec, "all")) return TLBF_OK;
    double v[6];
    const char *end = NULL;
    if (!strncmp(spec, "box:", 4)) {
        r->kind = TLBF_REGION_BOX;
        if (numbers(spec + 4, v, 6, &end) != 6 || *end)
            return tlbf_error_set(
                err, TLBF_EINVAL,
                "region '%s': box needs six numbers XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX", spec);
        for (int k = 0; k < 3; ++k) {
            r->lo[k] = v[k];
            r->hi[k] = v[k + 3];
            if (!(r->lo[k] <= r->hi[k]))
                return tlbf_error_set(err, TLBF_EINVAL,
                                      "region '%s': box minimum %g above its maximum %g", spec,
                                      r->lo[k], r->hi[k]);
        }
        return TLBF_OK;
    }
    if (!strncmp(spec, "ball:", 5)) {
        r->kind = TLBF_REGION_BALL;
        if (numbers(spec + 5, v, 4, &end) != 4 || *end || !(v[3] > 0))
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "region '%s': ball needs X,Y,Z,RADIUS with a positive radius",
                                  spec);
        memcpy(r->centers[0], v, 3 * sizeof *v);
        r->n_centers = 1;
        r->radius = v[3];
        return TLBF_OK;
    }
    if (!strncmp(spec, "near:", 5)) {
        r->kind = TLBF_REGION_NEAR;
        return parse_near(spec, spec + 5, lm, n_lm, r, err);
    }
    return tlbf_error_set(err, TLBF_EINVAL,
                          "region '%s': expected all, box:..., ball:... or near:... "
                          "(docs/meshes.md)",
                          spec);
}

static int inside(const tlbf_mesh_region *r, const double *x)
{
    switch (r->kind) {
    case TLBF_REGION_ALL: return 1;
    case TLBF_REGION_BOX:
        for (int k = 0; k < 3; ++k)
            if (!(x[k] >= r->lo[k] && x[k] <= r->hi[k])) return 0;
        return 1;
    case TLBF_REGION_BALL:
    case TLBF_REGION_NEAR:
        for (int c = 0; c < r->n_centers; ++c) {
            const double *o = r->centers[c];
            const double d2 = (x[0] - o[0]) * (x[0] - o[0]) + (x[1] - o[1]) * (x[1] - o[1]) +
                (x[2] - o[2]) * (x[2] - o[2]);
            if (d2 <= r->radius * r->radius) return 1;
        }
        return 0;
    }
    return 0;
}

int tlbf_mesh_region_points(const tlbf_mesh *m, const tlbf_mesh_region *r, double **points, int *n,
                            tlbf_error *err)
{
    *points = NULL;
    *n = 0;
    if (!m || m->n_vertices <= 0 || !m->vertices)
        return tlbf_error_set(err, TLBF_EINVAL, "region: the mesh has no vertices");
    double *out = malloc(3 * (size_t)m->n_vertices * sizeof *out);
    if (!out) return tlbf_error_set(err, TLBF_ENOMEM, "region: out of memory");
    int k = 0;
    for (int v = 0; v < m->n_vertices; ++v) {
        const double *x = m->vertices + 3 * v;
        if (!tlbf_all_finite(x, 3)) {
            free(out);
            return tlbf_error_set(err, TLBF_ENUMERIC,
                                  "region: vertex %d has a NaN or infinite coordinate", v);
        }
        if (inside(r, x)) memcpy(out + 3 * k++, x, 3 * sizeof *x);
    }
    *points = out;
    *n = k;
    return TLBF_OK;
}

/* ---------------------------------------------------------- landmarks */

void tlbf_mesh_landmarks_free(tlbf_mesh_landmark *lm, int n)
{
    for (int k = 0; lm && k < n; ++k)
        free(lm[k].name);
    free(lm);
}

static int landmark_entry(const char *path, const json_t *e, size_t k, tlbf_mesh_landmark *out,
                          tlbf_error *err)
{
    const json_t *name = json_object_get(e, "name"), *loc = json_object_get(e, "location");
    if (!json_is_string(name) || !json_string_length(name))
        return tlbf_error_set(err, TLBF_EPARSE, "%s: landmarks[%zu]: no \"name\" string", path, k);
    if (!json_is_array(loc) || json_array_size(loc) != 3)
        return tlbf_error_set(err, TLBF_EPARSE,
                              "%s: landmarks[%zu] '%s': \"location\" must be [x, y, z]", path, k,
                              json_string_value(name));
    for (size_t i = 0; i < 3; ++i) {
        const json_t *x = json_array_get(loc, i);
        if (!json_is_number(x) || !isfinite(json_number_value(x)))
            return tlbf_error_set(err, TLBF_EPARSE,
                                  "%s: landmarks[%zu] '%s': location[%zu] is not a finite number",
                                  path, k, json_string_value(name), i);
        out->point[i] = json_number_value(x);
    }
    out->name = tlbf_strdup(json_string_value(name));
    return out->name ? TLBF_OK : tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", path);
}

int tlbf_mesh_landmarks_read(const char *path, tlbf_mesh_landmark **landmarks, int *n,
                             tlbf_error *err)
{
    *landmarks = NULL;
    *n = 0;
    int rc = tlbf_check_input_file(path, "landmarks file", err);
    if (rc) return rc;
    json_error_t je;
    json_t *root = json_load_file(path, JSON_REJECT_DUPLICATES, &je);
    if (!root)
        return tlbf_error_set(err, TLBF_EPARSE, "%s:%d: not valid JSON: %s", path, je.line,
                              je.text);
    const json_t *arr = json_object_get(root, "landmarks");
    if (!json_is_array(arr)) {
        json_decref(root);
        return tlbf_error_set(err, TLBF_EPARSE, "%s: no \"landmarks\" array", path);
    }
    const size_t count = json_array_size(arr);
    tlbf_mesh_landmark *lm = calloc(count + 1, sizeof *lm);
    if (!lm) {
        json_decref(root);
        return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", path);
    }
    for (size_t k = 0; k < count && rc == TLBF_OK; ++k)
        rc = landmark_entry(path, json_array_get(arr, k), k, &lm[k], err);
    json_decref(root);
    if (rc) {
        tlbf_mesh_landmarks_free(lm, (int)count);
        return rc;
    }
    *landmarks = lm;
    *n = (int)count;
    return TLBF_OK;
}
