/* mesh_measure.c - what a bone mesh is: topology (closed, oriented,
 * degenerate and duplicate triangles), area, enclosed volume, centroid and,
 * with a density, the exact mass properties of the enclosed solid
 * (docs/meshes.md). The polyhedral integrals are the divergence theorem
 * over signed tetrahedra (Mirtich 1996; Eberly, "Polyhedral Mass
 * Properties"): written here, no packaged library computes them. */
#include "mesh_internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct edge {
    int lo, hi;  /* vertex indices, lo < hi */
    int forward; /* the triangle runs lo -> hi */
} edge;

static int edge_cmp(const void *a, const void *b)
{
    const edge *x = a, *y = b;
    if (x->lo != y->lo) return x->lo < y->lo ? -1 : 1;
    if (x->hi != y->hi) return x->hi < y->hi ? -1 : 1;
    return 0;
}

typedef struct tri_key {
    int v[3];
} tri_key;

static int tri_cmp(const void *a, const void *b)
{
    const tri_key *x = a, *y = b;
    for (int k = 0; k < 3; ++k)
        if (x->v[k] != y->v[k]) return x->v[k] < y->v[k] ? -1 : 1;
    return 0;
}

static void sort3(int v[3])
{
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2 - i; ++j)
            if (v[j] > v[j + 1]) {
                int t = v[j];
                v[j] = v[j + 1];
                v[j + 1] = t;
            }
}

/* Edge and face topology into p (triangles with a repeated vertex give no
 * edges). */
static int topology(const tlbf_mesh *m, tlbf_mesh_properties *p, tlbf_error *err)
{
    const size_t nt = (size_t)m->n_triangles;
    edge *e = malloc((3 * nt + 1) * sizeof *e);
    tri_key *k = malloc((nt + 1) * sizeof *k);
    if (!e || !k) {
        free(e);
        free(k);
        return tlbf_error_set(err, TLBF_ENOMEM, "mesh: out of memory for %zu triangles", nt);
    }
    size_t ne = 0;
    for (size_t t = 0; t < nt; ++t) {
        const int *v = m->triangles + 3 * t;
        memcpy(k[t].v, v, sizeof k[t].v);
        sort3(k[t].v);
        if (v[0] == v[1] || v[1] == v[2] || v[0] == v[2]) continue;
        for (int i = 0; i < 3; ++i) {
            int a = v[i], b = v[(i + 1) % 3];
            e[ne].lo = a < b ? a : b;
            e[ne].hi = a < b ? b : a;
            e[ne++].forward = a < b;
        }
    }
    qsort(e, ne, sizeof *e, edge_cmp);
    for (size_t i = 0; i < ne;) {
        size_t j = i + 1;
        while (j < ne && !edge_cmp(&e[i], &e[j]))
            ++j;
        if (j - i == 1)
            ++p->boundary_edges;
        else if (j - i > 2)
            ++p->nonmanifold_edges;
        else if (e[i].forward == e[i + 1].forward)
            ++p->misoriented_edges;
        i = j;
    }
    qsort(k, nt, sizeof *k, tri_cmp);
    for (size_t t = 1; t < nt; ++t)
        if (!tri_cmp(&k[t - 1], &k[t])) ++p->duplicate_triangles;
    free(e);
    free(k);
    p->closed = nt > 0 && p->boundary_edges == 0 && p->nonmanifold_edges == 0;
    p->oriented = p->closed && p->misoriented_edges == 0;
    return TLBF_OK;
}

/* Integrals over the solid (signed tetrahedra from the origin o): volume,
 * first moments s[3], second moments ss[6] (xx yy zz xy xz yz), area, and
 * volume_scale = sum |a||b||c| / 6, the Hadamard bound on the tetrahedra
 * that scales the rounding error of the volume. */
static void integrals(const tlbf_mesh *m, const double o[3], double diag2, double *volume,
                      double *volume_scale, double s[3], double ss[6], double *area,
                      int *degenerate)
{
    *volume = *volume_scale = *area = 0.0;
    memset(s, 0, 3 * sizeof *s);
    memset(ss, 0, 6 * sizeof *ss);
    for (int t = 0; t < m->n_triangles; ++t) {
        const int *v = m->triangles + 3 * t;
        double a[3], b[3], c[3];
        for (int i = 0; i < 3; ++i) {
            a[i] = m->vertices[3 * v[0] + i] - o[i];
            b[i] = m->vertices[3 * v[1] + i] - o[i];
            c[i] = m->vertices[3 * v[2] + i] - o[i];
        }
        const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]},
                     w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        const double cr[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2],
                              u[0] * w[1] - u[1] * w[0]};
        const double twice_area = sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
        if (v[0] == v[1] || v[1] == v[2] || v[0] == v[2] || twice_area <= 1e-14 * diag2)
            ++*degenerate;
        *area += 0.5 * twice_area;
        const double det = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
            a[2] * (b[0] * c[1] - b[1] * c[0]);
        *volume += det / 6.0;
        *volume_scale += sqrt((a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) *
                              (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]) *
                              (c[0] * c[0] + c[1] * c[1] + c[2] * c[2])) /
            6.0;
        for (int i = 0; i < 3; ++i) {
            s[i] += det / 24.0 * (a[i] + b[i] + c[i]);
            ss[i] += det / 60.0 *
                (a[i] * a[i] + b[i] * b[i] + c[i] * c[i] + a[i] * b[i] + a[i] * c[i] + b[i] * c[i]);
        }
        static const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
        for (int q = 0; q < 3; ++q) {
            const int i = pairs[q][0], j = pairs[q][1];
            ss[3 + q] += det / 120.0 *
                (2 * a[i] * a[j] + 2 * b[i] * b[j] + 2 * c[i] * c[j] + a[i] * b[j] + a[j] * b[i] +
                 a[i] * c[j] + a[j] * c[i] + b[i] * c[j] + b[j] * c[i]);
        }
    }
}

/* Whether the symmetric 3x3 matrix (xx yy zz xy xz yz) plus shift * I is
 * positive definite: its Cholesky factor exists (three pivots by hand; a
 * 3x3 needs no library and no allocation). */
static int positive_definite_sym3(const double v[6], double shift)
{
    const double a00 = v[0] + shift, a11 = v[1] + shift, a22 = v[2] + shift;
    if (!(a00 > 0.0)) return 0;
    const double l10 = v[3] / sqrt(a00), l20 = v[4] / sqrt(a00);
    const double p1 = a11 - l10 * l10;
    if (!(p1 > 0.0)) return 0;
    const double l21 = (v[5] - l20 * l10) / sqrt(p1);
    return a22 - l20 * l20 - l21 * l21 > 0.0;
}

static int measure(const tlbf_mesh *m, double density, int allow_open, tlbf_mesh_properties *p,
                   tlbf_error *err)
{
    memset(p, 0, sizeof *p);
    if (!m || m->n_vertices <= 0 || m->n_triangles <= 0 || !m->vertices || !m->triangles)
        return tlbf_error_set(err, TLBF_EINVAL, "mesh: no vertices or no triangles");
    if (!(density == density) || isinf(density))
        return tlbf_error_set(err, TLBF_EINVAL, "mesh: the density must be a finite number");
    p->triangles = m->n_triangles;
    p->vertices = m->n_vertices;
    for (int i = 0; i < 3; ++i) {
        p->bbox_min[i] = INFINITY;
        p->bbox_max[i] = -INFINITY;
    }
    for (int v = 0; v < m->n_vertices; ++v)
        for (int i = 0; i < 3; ++i) {
            const double x = m->vertices[3 * v + i];
            if (!isfinite(x))
                return tlbf_error_set(err, TLBF_ENUMERIC,
                                      "mesh: vertex %d has a NaN or infinite coordinate", v);
            p->bbox_min[i] = fmin(p->bbox_min[i], x);
            p->bbox_max[i] = fmax(p->bbox_max[i], x);
        }
    for (int t = 0; t < 3 * m->n_triangles; ++t)
        if (m->triangles[t] < 0 || m->triangles[t] >= m->n_vertices)
            return tlbf_error_set(err, TLBF_EINVAL, "mesh: triangle %d refers to vertex %d of %d",
                                  t / 3, m->triangles[t], m->n_vertices);
    int rc = topology(m, p, err);
    if (rc) return rc;
    /* the origin at the box centre keeps the moments well conditioned */
    double o[3], diag2 = 0.0, vol, vol_scale, s[3], ss[6];
    for (int i = 0; i < 3; ++i) {
        o[i] = 0.5 * (p->bbox_min[i] + p->bbox_max[i]);
        diag2 += (p->bbox_max[i] - p->bbox_min[i]) * (p->bbox_max[i] - p->bbox_min[i]);
    }
    integrals(m, o, diag2, &vol, &vol_scale, s, ss, &p->area, &p->degenerate_triangles);
    int finite = isfinite(diag2) && isfinite(p->area) && isfinite(vol);
    for (int i = 0; i < 6; ++i)
        finite = finite && isfinite(ss[i]) && (i >= 3 || isfinite(s[i]));
    if (!finite)
        return tlbf_error_set(err, TLBF_ENUMERIC,
                              "mesh: the coordinates are too large to measure (the area, volume "
                              "or moments overflow; box %g .. %g)",
                              fmin(fmin(p->bbox_min[0], p->bbox_min[1]), p->bbox_min[2]),
                              fmax(fmax(p->bbox_max[0], p->bbox_max[1]), p->bbox_max[2]));
    /* A volume within rounding of zero (a flat or self-cancelling surface far
     * from its box centre) is zero: its s/vol would put the centroid and
     * mass centre anywhere. The bound is generous (1e3 eps of the Hadamard
     * sum); a real bone of a million triangles clears it by eight orders. */
    const double vol_bound = 1e3 * DBL_EPSILON * vol_scale;
    if (fabs(vol) <= vol_bound) vol = 0.0;
    /* an inside-out (consistently inward) surface encloses the same solid */
    const double sign = vol < 0 ? -1.0 : 1.0;
    p->volume_valid = p->oriented;
    p->volume = sign * vol;
    for (int i = 0; i < 3; ++i)
        p->centroid[i] = vol != 0.0 ? o[i] + s[i] / vol : o[i];
    if (density <= 0.0) return TLBF_OK;
    if (!p->oriented && !allow_open)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "mesh: mass properties need a closed, consistently oriented "
                              "surface; this one has %d boundary, %d non-manifold and %d "
                              "misoriented edges",
                              p->boundary_edges, p->nonmanifold_edges, p->misoriented_edges);
    if (vol == 0.0)
        return tlbf_error_set(err, TLBF_ENUMERIC, "mesh: the surface encloses no volume");
    p->density = density;
    p->mass_valid = p->oriented;
    p->mass = density * p->volume;
    double c[3]; /* mass centre relative to o */
    for (int i = 0; i < 3; ++i) {
        c[i] = s[i] / vol;
        p->mass_center[i] = o[i] + c[i];
    }
    /* second moments about o, then shifted to the mass centre (parallel axes) */
    const double r = density * sign, M = p->mass;
    const double xx = r * ss[0] - M * c[0] * c[0], yy = r * ss[1] - M * c[1] * c[1],
                 zz = r * ss[2] - M * c[2] * c[2], xy = r * ss[3] - M * c[0] * c[1],
                 xz = r * ss[4] - M * c[0] * c[2], yz = r * ss[5] - M * c[1] * c[2];
    p->inertia[0] = yy + zz;
    p->inertia[1] = xx + zz;
    p->inertia[2] = xx + yy;
    p->inertia[3] = -xy;
    p->inertia[4] = -xz;
    p->inertia[5] = -yz;
    if (!isfinite(p->mass) || !tlbf_all_finite(p->inertia, 6) ||
        !tlbf_all_finite(p->mass_center, 3))
        return tlbf_error_set(err, TLBF_ENUMERIC,
                              "mesh: the mass properties overflow at density %g", density);
    if (p->mass_valid) {
        /* A solid's mass centre lies in its box and its second-moment matrix
         * is positive semidefinite. A closed, oriented surface can break both
         * only if it bounds no solid (a component inside-out and outside the
         * others: a signed mass) or its moments were lost to cancellation;
         * either way the numbers are an error, not a result. (A hollow bone,
         * its cavity inside-out within the outer surface, passes. An open
         * surface's estimate has no such guarantee; it is mass_valid 0.) */
        const double slack = 1e-9 * sqrt(diag2);
        for (int i = 0; i < 3; ++i)
            if (!(p->mass_center[i] >= p->bbox_min[i] - slack &&
                  p->mass_center[i] <= p->bbox_max[i] + slack))
                return tlbf_error_set(err, TLBF_ENUMERIC,
                                      "mesh: the mass centre (%g %g %g) falls outside the "
                                      "bounding box: the surface bounds no solid (an "
                                      "inside-out component?) or its moments are lost to "
                                      "rounding",
                                      p->mass_center[0], p->mass_center[1], p->mass_center[2]);
        const double second[6] = {xx, yy, zz, xy, xz, yz}, trace = xx + yy + zz;
        if (!(trace > 0.0) || !positive_definite_sym3(second, 1e-9 * trace))
            return tlbf_error_set(err, TLBF_ENUMERIC,
                                  "mesh: the second moments (xx yy zz %g %g %g, xy xz yz %g %g "
                                  "%g) are not positive semidefinite: the surface bounds no "
                                  "solid (an inside-out component?) or its moments are lost "
                                  "to rounding",
                                  xx, yy, zz, xy, xz, yz);
    }
    return TLBF_OK;
}

int tlbf_mesh_measure(const tlbf_mesh *m, double density, tlbf_mesh_properties *p, tlbf_error *err)
{
    return measure(m, density, 0, p, err);
}

int tlbf_mesh_measure_estimate(const tlbf_mesh *m, double density, tlbf_mesh_properties *p,
                               tlbf_error *err)
{
    return measure(m, density, 1, p, err);
}
