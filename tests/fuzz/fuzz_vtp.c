/* fuzz_vtp.c - libFuzzer target for OpenSim's bone meshes: the .vtp reader
 * (tlbf_mesh_read_vtp_memory) and the measurements of what it reads
 * (tlbf_mesh_measure, with and without a density). Any bytes give a mesh or
 * an error that follows the contract of fuzz_common.h naming the file; a
 * mesh has vertices, triangles whose indices are in range and finite
 * coordinates, and measures (or fails with a message) without a crash;
 * closed, oriented surfaces have a non-negative volume and, with a density,
 * a non-negative mass and principal moments obeying the triangle
 * inequality (relative 1e-6). docs/fuzzing.md. */
#include "fuzz_common.h"
#include "tlbf_mesh.h"

#include <math.h>

static void check_properties(const tlbf_mesh *m)
{
    tlbf_mesh_properties p;
    tlbf_error err;
    int rc = tlbf_mesh_measure(m, 0.0, &p, &err);
    fuzz_check_result("tlbf_mesh_measure", rc, &err, "mesh");
    if (rc) return;
    FUZZ_REQUIRE(p.triangles == m->n_triangles && p.vertices == m->n_vertices,
                 "counts %d %d for a mesh of %d %d", p.triangles, p.vertices, m->n_triangles,
                 m->n_vertices);
    FUZZ_REQUIRE(p.area >= 0 && isfinite(p.area), "area %g", p.area);
    FUZZ_REQUIRE(!p.oriented || p.closed, "oriented but not closed");
    FUZZ_REQUIRE(!p.volume_valid || p.volume >= 0, "volume %g of a closed, oriented surface",
                 p.volume);
    rc = tlbf_mesh_measure(m, 1000.0, &p, &err);
    fuzz_check_result("tlbf_mesh_measure (density)", rc, &err, "mesh");
    if (rc || !(p.mass > 0)) return;
    const double *I = p.inertia;
    const double tr = I[0] + I[1] + I[2], tol = 1e-6 * fabs(tr) + 1e-300;
    FUZZ_REQUIRE(isfinite(tr), "inertia not finite");
    FUZZ_REQUIRE(I[0] + I[1] >= I[2] - tol && I[0] + I[2] >= I[1] - tol &&
                     I[1] + I[2] >= I[0] - tol,
                 "moments %g %g %g break the triangle inequality", I[0], I[1], I[2]);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    tlbf_mesh m;
    tlbf_error err;
    int rc = tlbf_mesh_read_vtp_memory((const char *)data, size, "fuzz.vtp", &m, &err);
    fuzz_check_result("tlbf_mesh_read_vtp_memory", rc, &err, "fuzz.vtp");
    if (rc) return 0;
    FUZZ_REQUIRE(m.n_vertices > 0 && m.n_triangles > 0, "a mesh of %d vertices, %d triangles",
                 m.n_vertices, m.n_triangles);
    for (int k = 0; k < 3 * m.n_triangles; ++k)
        FUZZ_REQUIRE(m.triangles[k] >= 0 && m.triangles[k] < m.n_vertices,
                     "triangle index %d of %d vertices", m.triangles[k], m.n_vertices);
    for (int k = 0; k < 3 * m.n_vertices; ++k)
        FUZZ_REQUIRE(isfinite(m.vertices[k]), "vertex coordinate %g", m.vertices[k]);
    check_properties(&m);
    tlbf_mesh_free(&m);
    return 0;
}
