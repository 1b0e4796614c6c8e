/* scene_shapes.c - wrap surfaces as triangle meshes, muscle colours, and the
 * extent of a frame (docs/views.md). Tessellation is hand-written: a few
 * lines per shape that no Debian library offers on its own (assimp imports,
 * it does not generate primitives). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "tlbf_views.h"

static const double two_pi = 6.283185307179586;

enum { RING = 32, BANDS = 16 };

/* A (rows+1) x (cols) grid of points closed round in cols, as triangles. */
static int grid_mesh(int rows, int cols, tlbf_mesh *m, tlbf_error *err)
{
    m->n_vertices = (rows + 1) * cols;
    m->n_triangles = 2 * rows * cols;
    m->vertices = calloc(3 * (size_t)m->n_vertices, sizeof *m->vertices);
    m->triangles = calloc(3 * (size_t)m->n_triangles, sizeof *m->triangles);
    if (!m->vertices || !m->triangles) {
        tlbf_mesh_free(m);
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory for a wrap surface");
    }
    int t = 0;
    for (int i = 0; i < rows; ++i)
        for (int j = 0; j < cols; ++j) {
            const int a = i * cols + j, b = i * cols + (j + 1) % cols, c = a + cols, d = b + cols;
            int *tr = m->triangles + 3 * t;
            tr[0] = a, tr[1] = b, tr[2] = d, tr[3] = a, tr[4] = d, tr[5] = c;
            t += 2;
        }
    return TLBF_OK;
}

int tlbf_scene_wrap_mesh(const tlbf_wrap_object_desc *w, tlbf_mesh *m, tlbf_error *err)
{
    memset(m, 0, sizeof *m);
    const int torus = w->type == TLBF_WRAP_TORUS, cyl = w->type == TLBF_WRAP_CYLINDER;
    const int rows = cyl ? 1 : BANDS * (torus ? 2 : 1);
    int rc = grid_mesh(rows, RING, m, err);
    if (rc) return rc;
    double ax[3] = {w->radius, w->radius, w->radius};
    if (w->type == TLBF_WRAP_ELLIPSOID) memcpy(ax, w->radii, sizeof ax);
    for (int i = 0; i <= rows; ++i)
        for (int j = 0; j < RING; ++j) {
            double *x = m->vertices + 3 * (i * RING + j);
            const double phi = two_pi * j / RING, s = (double)i / rows;
            if (cyl) {
                x[0] = w->radius * cos(phi), x[1] = w->radius * sin(phi);
                x[2] = (s - 0.5) * w->length;
            } else if (torus) { /* OpenSim's WrapTorus: ring of outer_radius in the xy
                                 * plane, tube of inner_radius */
                const double ring = w->outer_radius, tube = w->inner_radius, th = two_pi * s;
                x[0] = (ring + tube * cos(th)) * cos(phi),
                x[1] = (ring + tube * cos(th)) * sin(phi);
                x[2] = tube * sin(th);
            } else {
                const double th = 3.141592653589793 * s;
                x[0] = ax[0] * sin(th) * cos(phi), x[1] = ax[1] * sin(th) * sin(phi);
                x[2] = ax[2] * cos(th);
            }
        }
    return TLBF_OK;
}

void tlbf_scene_muscle_color(double v, double vmax, float rgb[3])
{
    if (!isfinite(v) || !(vmax > 0)) {
        rgb[0] = 0.80f, rgb[1] = 0.10f, rgb[2] = 0.10f;
        return;
    }
    const double s = fmin(1.0, fmax(0.0, v / vmax));
    rgb[0] = (float)(0.15 + 0.80 * s), rgb[1] = (float)(0.20 * (1 - s) + 0.05);
    rgb[2] = (float)(0.85 * (1 - s) + 0.05);
}

static void grow(double lo[3], double hi[3], const double x[3])
{
    for (int i = 0; i < 3; ++i) {
        if (!isfinite(x[i])) return;
    }
    for (int i = 0; i < 3; ++i) {
        lo[i] = fmin(lo[i], x[i]);
        hi[i] = fmax(hi[i], x[i]);
    }
}

static void to_ground(const tlbf_sb_transform *X, const double b[3], double g[3])
{
    for (int i = 0; i < 3; ++i)
        g[i] = X->p[i] + X->R[i] * b[0] + X->R[i + 3] * b[1] + X->R[i + 6] * b[2];
}

void tlbf_scene_bounds(const tlbf_scene *sc, int f, double lo[3], double hi[3])
{
    for (int i = 0; i < 3; ++i)
        lo[i] = INFINITY, hi[i] = -INFINITY;
    if (f < 0 || f >= sc->n_frames) return;
    const tlbf_scene_frame *fr = &sc->frames[f];
    for (int k = 0; k < sc->n_bones; ++k) {
        const tlbf_mesh *m = &sc->bones[k].mesh;
        for (int v = 0; v < m->n_vertices; ++v) {
            double g[3];
            to_ground(&fr->body_pose[sc->bones[k].body], m->vertices + 3 * v, g);
            grow(lo, hi, g);
        }
    }
    for (int k = 0; k < fr->poly_start[sc->n_muscles]; ++k)
        grow(lo, hi, fr->poly + 3 * k);
    for (int b = 0; b < sc->n_bodies; ++b)
        grow(lo, hi, fr->body_pose[b].p);
    if (!(lo[0] <= hi[0]))
        for (int i = 0; i < 3; ++i)
            lo[i] = -0.5, hi[i] = 0.5;
}
