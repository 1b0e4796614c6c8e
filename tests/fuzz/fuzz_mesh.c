/* fuzz_mesh.c - libFuzzer target for the mesh analysis (meshes/tlbf_mesh.h):
 * the bytes are a region spec line, then a mesh as text ("v x y z" and
 * "f i j k" lines, 0-based, any numbers, NaN and huge ones included, up to
 * 256 of each). The mesh is measured (with and without a density, and as an
 * estimate), queried (closest point, winding number) at the region's
 * centre, and in every other input the region's vertices are fitted with
 * one shape (the input's size modulo 4 picks it). Contract:
 * every call returns 0 or a TLBF_E* code with a message (fuzz_common.h);
 * a closest point is on the mesh's bounding box (to rounding) at a
 * distance no larger than to any vertex; a fit's sizes and residuals are
 * finite and non-negative. docs/fuzzing.md. */
#include "fuzz_common.h"
#include "tlbf_mesh.h"

#include <math.h>

#define MAX_ELEMENTS 256

static void parse_mesh(const char *s, tlbf_mesh *m, double *vbuf, int *tbuf)
{
    m->vertices = vbuf;
    m->triangles = tbuf;
    m->n_vertices = m->n_triangles = 0;
    while (*s) {
        if (s[0] == 'v' && s[1] == ' ' && m->n_vertices < MAX_ELEMENTS) {
            double *v = vbuf + 3 * m->n_vertices;
            if (sscanf(s + 2, "%lf %lf %lf", &v[0], &v[1], &v[2]) == 3) ++m->n_vertices;
        } else if (s[0] == 'f' && s[1] == ' ' && m->n_triangles < MAX_ELEMENTS) {
            int *t = tbuf + 3 * m->n_triangles;
            if (sscanf(s + 2, "%d %d %d", &t[0], &t[1], &t[2]) == 3) ++m->n_triangles;
        }
        const char *nl = strchr(s, '\n');
        if (!nl) break;
        s = nl + 1;
    }
}

static void check_fit(const double *pts, int n, tlbf_wrap_type shape)
{
    tlbf_mesh_fit f;
    tlbf_error err;
    int rc = tlbf_mesh_fit_shape(pts, n, shape, &f, &err);
    fuzz_check_result("tlbf_mesh_fit_shape", rc, &err, "fit");
    if (rc) return;
    FUZZ_REQUIRE(isfinite(f.rms) && f.rms >= 0 && f.sigma > 0 && f.max_distance >= f.inlier_rms,
                 "fit residuals rms %g sigma %g max %g inlier rms %g", f.rms, f.sigma,
                 f.max_distance, f.inlier_rms);
    FUZZ_REQUIRE(f.radius >= 0 && f.ring_radius >= 0 && f.radii[0] >= 0 && f.radii[1] >= 0 &&
                     f.radii[2] >= 0 &&
                     isfinite(f.radius + f.ring_radius + f.radii[0] + f.radii[1] + f.radii[2]),
                 "fit sizes %g %g %g %g %g", f.radius, f.ring_radius, f.radii[0], f.radii[1],
                 f.radii[2]);
    FUZZ_REQUIRE(f.n_inliers >= 0 && f.n_inliers <= n, "inliers %d of %d", f.n_inliers, n);
}

static void check_queries(const tlbf_mesh *m, const double p[3])
{
    tlbf_mesh_properties pr;
    tlbf_error err;
    int rc = tlbf_mesh_measure(m, 0.0, &pr, &err);
    fuzz_check_result("tlbf_mesh_measure", rc, &err, "mesh");
    if (rc) return; /* NaN, indices out of range: the queries assume a measurable mesh */
    rc = tlbf_mesh_measure(m, 1850.0, &pr, &err);
    fuzz_check_result("tlbf_mesh_measure (density)", rc, &err, "mesh");
    rc = tlbf_mesh_measure_estimate(m, 1850.0, &pr, &err);
    fuzz_check_result("tlbf_mesh_measure_estimate", rc, &err, "mesh");
    double x[3], d;
    int tri;
    rc = tlbf_mesh_closest_point(m, p, x, &d, &tri, &err);
    fuzz_check_result("tlbf_mesh_closest_point", rc, &err, "closest point");
    if (rc == 0) {
        FUZZ_REQUIRE(tri >= 0 && tri < m->n_triangles, "closest triangle %d of %d", tri,
                     m->n_triangles);
        double span = 0;
        for (int i = 0; i < 3; ++i)
            span = fmax(span, pr.bbox_max[i] - pr.bbox_min[i]);
        const double tol = 1e-9 * (span + fabs(p[0]) + fabs(p[1]) + fabs(p[2])) + 1e-300;
        for (int i = 0; i < 3; ++i)
            FUZZ_REQUIRE(x[i] >= pr.bbox_min[i] - tol && x[i] <= pr.bbox_max[i] + tol,
                         "closest point %g outside the box [%g, %g]", x[i], pr.bbox_min[i],
                         pr.bbox_max[i]);
        for (int k = 0; k < 3 * m->n_triangles; ++k) {
            const double *v = m->vertices + 3 * m->triangles[k];
            const double dv = sqrt((v[0] - p[0]) * (v[0] - p[0]) + (v[1] - p[1]) * (v[1] - p[1]) +
                                   (v[2] - p[2]) * (v[2] - p[2]));
            FUZZ_REQUIRE(d <= dv * (1 + 1e-12) + tol, "closest distance %g beyond vertex's %g", d,
                         dv);
        }
    }
    const double w = tlbf_mesh_winding_number(m, p);
    FUZZ_REQUIRE(!isnan(w) || !tlbf_all_finite(p, 3), "winding number NaN at a finite point");
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *text = fuzz_text(data, size);
    char *nl = strchr(text, '\n');
    const char *body = nl ? nl + 1 : "";
    if (nl) *nl = '\0';
    static double vbuf[3 * MAX_ELEMENTS];
    static int tbuf[3 * MAX_ELEMENTS];
    tlbf_mesh m;
    parse_mesh(body, &m, vbuf, tbuf);
    static const tlbf_mesh_landmark lm[2] = {{"a", {0, 0, 0}}, {"b", {1, 1, 1}}};
    tlbf_mesh_region region;
    tlbf_error err;
    int rc = tlbf_mesh_region_parse(text, lm, 2, &region, &err);
    fuzz_check_result("tlbf_mesh_region_parse", rc, &err, "region");
    double p[3] = {0.25, 0.5, 0.125};
    if (rc == 0 && region.n_centers > 0) memcpy(p, region.centers[0], sizeof p);
    if (m.n_vertices > 0 && m.n_triangles > 0) check_queries(&m, p);
    if (rc == 0 && m.n_vertices > 0) {
        double *pts = NULL;
        int n = 0;
        rc = tlbf_mesh_region_points(&m, &region, &pts, &n, &err);
        fuzz_check_result("tlbf_mesh_region_points", rc, &err, "region");
        FUZZ_REQUIRE(rc || (n >= 0 && n <= m.n_vertices), "%d region points of %d", n,
                     m.n_vertices);
        /* the fits are the slow part: in every other input, one shape (from
         * the input's size), two dozen points at most */
        if (rc == 0 && size % 8 < 4) check_fit(pts, n < 24 ? n : 24, (tlbf_wrap_type)(size % 4));
        free(pts);
    }
    free(text);
    return 0;
}
