/* bench_meshes.c - reading and measuring bone meshes against assimp's own
 * import of the same file, and the wrap-surface fits (docs/meshes.md,
 * "Speed"). A closed UV sphere of about --triangles N triangles (default
 * 1,000,000; 20,000 in --quick and --callgrind) is written as binary STL;
 * each region reads or measures it in turn:
 *   assimp_import   aiImportFile + aiReleaseImport, no post-processing
 *                   beyond the node transforms tlbf asks for too (the peer)
 *   tlbf_read       tlbf_mesh_read: assimp, the damage guards, the copy and
 *                   the weld of identical vertices
 *   tlbf_measure    tlbf_mesh_measure with a density: topology (edge sort),
 *                   area, volume, mass properties
 *   fit_<shape>     tlbf_mesh_fit_shape on 2,000 noisy points of each shape
 * and prints the times per million triangles (read, measure) and per fit,
 * wall (the benchmark kit's figures) and CPU time of the process (which the
 * load of a shared machine does not inflate), with tlbf_read /
 * assimp_import as the ratio. Not a test: times depend on the machine; the
 * ratios are taken in one run. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_bench.h"
#include "tlbf_mesh.h"

#include <assimp/cimport.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define PI 3.14159265358979323846

/* CPU seconds of this process: on a shared machine the wall time of the
 * kit's figures carries the other users' load, the CPU time does not. */
static double cpu_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

typedef struct options {
    const char *out;
    long triangles;
    int batches, quick, callgrind;
} options;

static int parse(int argc, char **argv, options *o)
{
    o->out = ".";
    o->triangles = 1000000;
    o->batches = 7;
    o->quick = o->callgrind = 0;
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--out") && i + 1 < argc)
            o->out = argv[++i];
        else if (!strcmp(argv[i], "--triangles") && i + 1 < argc)
            o->triangles = atol(argv[++i]);
        else if (!strcmp(argv[i], "--batches") && i + 1 < argc)
            o->batches = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--quick"))
            o->quick = 1;
        else if (!strcmp(argv[i], "--callgrind"))
            o->callgrind = 1;
        else {
            const int help = !strcmp(argv[i], "--help");
            fprintf(help ? stdout : stderr,
                    "usage: bench_meshes [--out DIR] [--triangles N] [--batches N] [--quick] "
                    "[--callgrind]\n");
            return help ? 0 : 2;
        }
    }
    if (o->triangles < 1000 || o->triangles > 20000000 || o->batches < 1) {
        fprintf(stderr, "bench_meshes: error: --triangles 1000..20000000, --batches >= 1\n");
        return 2;
    }
    return -1;
}

static int fail(const tlbf_error *err)
{
    fprintf(stderr, "bench_meshes: error: %s\n", err->message);
    return 1;
}

/* A UV sphere of n rings (4 n^2 triangles) as binary STL. */
static int write_sphere_stl(const char *path, int n, long *triangles, tlbf_error *err)
{
    FILE *f = fopen(path, "wb");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot write", path);
    const int seg = 2 * n;
    const uint32_t nt = (uint32_t)(2 * seg + 2 * seg * (n - 2));
    unsigned char head[84] = {0};
    memcpy(head + 80, &nt, 4);
    fwrite(head, 1, 84, f);
    const double r = 0.024;
#define P(i, j, out)                                                                               \
    do {                                                                                           \
        const double th = PI * (i) / n, ph = 2 * PI * ((j) % seg) / seg;                           \
        const double st = (i) == 0 || (i) == n ? 0.0 : sin(th); /* one point per pole */           \
        (out)[0] = (float)(r * st * cos(ph));                                                      \
        (out)[1] = (float)(r * st * sin(ph));                                                      \
        (out)[2] = (float)(r * cos(th));                                                           \
    } while (0)
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < seg; ++j) {
            float rec[12] = {0}, a[3], b[3], c[3], d[3];
            P(i, j, a);
            P(i + 1, j, b);
            P(i + 1, j + 1, c);
            P(i, j + 1, d);
            uint16_t attr = 0;
            if (i < n - 1) { /* a b c, except at the bottom pole */
                memcpy(rec + 3, a, 12), memcpy(rec + 6, b, 12), memcpy(rec + 9, c, 12);
                fwrite(rec, 4, 12, f), fwrite(&attr, 2, 1, f);
            }
            if (i > 0) { /* a c d, except at the top pole */
                memcpy(rec + 3, a, 12), memcpy(rec + 6, c, 12), memcpy(rec + 9, d, 12);
                fwrite(rec, 4, 12, f), fwrite(&attr, 2, 1, f);
            }
        }
#undef P
    *triangles = nt;
    return fclose(f) ? tlbf_error_set(err, TLBF_EIO, "%s: cannot write", path) : TLBF_OK;
}

/* 2000 noisy points (0.05 mm) on each shape, in a rotated frame. */
static void shape_points(tlbf_wrap_type shape, double *p, int n)
{
    double R[9];
    const double q[3] = {0.3, -0.8, 1.2};
    tlbf_rotation_from_xyz(q, R);
    unsigned s = 7;
    for (int k = 0; k < n; ++k) {
        double u[4];
        for (int i = 0; i < 4; ++i) {
            s = s * 1103515245u + 12345u;
            u[i] = ((s >> 8) & 0xffffff) / 16777216.0;
        }
        const double noise = 5e-5 * (u[3] - 0.5) * 3.46, a = 2 * PI * u[0], b = 2 * PI * u[1];
        double l[3];
        if (shape == TLBF_WRAP_SPHERE || shape == TLBF_WRAP_ELLIPSOID) {
            const double ct = 2 * u[1] - 1, st = sqrt(1 - ct * ct);
            const double e[3] = {0.03, shape == TLBF_WRAP_SPHERE ? 0.03 : 0.02,
                                 shape == TLBF_WRAP_SPHERE ? 0.03 : 0.012};
            l[0] = (e[0] + noise) * st * cos(a), l[1] = (e[1] + noise) * st * sin(a),
            l[2] = (e[2] + noise) * ct;
        } else if (shape == TLBF_WRAP_CYLINDER) {
            l[0] = (0.008 + noise) * cos(a), l[1] = (0.008 + noise) * sin(a),
            l[2] = 0.04 * (u[1] - 0.5);
        } else {
            l[0] = (0.03 + (0.01 + noise) * cos(b)) * cos(a);
            l[1] = (0.03 + (0.01 + noise) * cos(b)) * sin(a);
            l[2] = (0.01 + noise) * sin(b);
        }
        for (int i = 0; i < 3; ++i)
            p[3 * k + i] = 0.01 * i + R[i] * l[0] + R[i + 3] * l[1] + R[i + 6] * l[2];
    }
}

enum { ASSIMP, READ, MEASURE, FIT0, NREGION = FIT0 + 4 };
static const char *const region_names[NREGION] = {"assimp_import", "tlbf_read",    "tlbf_measure",
                                                  "fit_sphere",    "fit_cylinder", "fit_ellipsoid",
                                                  "fit_torus"};

static int run_region(int r, const char *stl, const double *pts, int npts, tlbf_error *err)
{
    if (r == ASSIMP) {
        const struct aiScene *s = aiImportFile(stl, aiProcess_PreTransformVertices);
        if (!s) return tlbf_error_set(err, TLBF_EPARSE, "assimp: %s", aiGetErrorString());
        aiReleaseImport(s);
        return TLBF_OK;
    }
    if (r == READ || r == MEASURE) {
        static tlbf_mesh m; /* read once for the measuring region */
        if (r == READ || m.n_triangles == 0) {
            tlbf_mesh_free(&m);
            int rc = tlbf_mesh_read(stl, &m, err);
            if (rc || r == READ) return rc;
        }
        tlbf_mesh_properties p;
        return tlbf_mesh_measure(&m, 1850.0, &p, err);
    }
    tlbf_mesh_fit f;
    return tlbf_mesh_fit_shape(pts + (size_t)(r - FIT0) * 3 * npts, npts,
                               (tlbf_wrap_type)(r - FIT0), &f, err);
}

int main(int argc, char **argv)
{
    options o;
    const int prc = parse(argc, argv, &o);
    if (prc >= 0) return prc;
    tlbf_bench b;
    tlbf_error err = {0};
    if (tlbf_bench_open(&b, "bench_meshes", tlbf_bench_mode_select(o.callgrind, o.quick), &err))
        return fail(&err);
    if (b.mode != TLBF_BENCH_TIMING)
        o.triangles = 20000, o.batches = b.mode == TLBF_BENCH_QUICK ? 2 : 1;
    if (tlbf_bench_make_dirs(o.out, &err)) return fail(&err);
    char stl[4200];
    snprintf(stl, sizeof stl, "%s/bench_meshes_sphere.stl", o.out);
    long nt = 0;
    const int rings = (int)ceil(sqrt((double)o.triangles / 4.0));
    if (write_sphere_stl(stl, rings, &nt, &err)) return fail(&err);
    enum { NPTS = 2000 };
    double *pts = malloc(4 * 3 * NPTS * sizeof *pts);
    if (!pts) return fail(&err);
    for (int s = 0; s < 4; ++s)
        shape_points((tlbf_wrap_type)s, pts + (size_t)s * 3 * NPTS, NPTS);
    tlbf_bench_series ser[NREGION];
    double *cpu = calloc((size_t)NREGION * (size_t)o.batches, sizeof *cpu), cpu_med[NREGION];
    if (!cpu) return fail(&err);
    for (int r = 0; r < NREGION; ++r)
        if (tlbf_bench_series_init(&ser[r], o.batches, &err)) return fail(&err);
    for (int r = 0; r < NREGION; ++r) {
        if (run_region(r, stl, pts, NPTS, &err)) return fail(&err); /* warm-up */
        for (int k = 0; k < o.batches; ++k) {
            const double c0 = cpu_s();
            tlbf_bench_mark m = tlbf_bench_start(&b);
            const int rc = run_region(r, stl, pts, NPTS, &err);
            tlbf_bench_sample x = tlbf_bench_stop(&b, &m);
            cpu[r * o.batches + k] = cpu_s() - c0;
            if (rc) return fail(&err);
            tlbf_bench_series_push(&ser[r], &x, 1);
            if (b.mode == TLBF_BENCH_CALLGRIND)
                tlbf_bench_series_callgrind(&ser[r], tlbf_bench_dump(&b, region_names[r]), 1);
        }
    }
    for (int r = 0; r < NREGION; ++r) {
        qsort(cpu + r * o.batches, (size_t)o.batches, sizeof *cpu, cmp_double);
        cpu_med[r] = cpu[r * o.batches + o.batches / 2];
    }
    json_t *par = tlbf_bench_parameters(&b);
    json_object_set_new(par, "triangles", json_integer(nt));
    json_object_set_new(par, "format", json_string("binary STL"));
    json_object_set_new(par, "fit_points", json_integer(NPTS));
    json_object_set_new(par, "batches", json_integer(o.batches));
    printf("bench_meshes: %ld triangles (binary STL), %d batches; instructions: perf %s; "
           "callgrind %s\n",
           nt, o.batches, b.perf_status, b.callgrind_status);
    printf("%-14s %6s %10s %12s %10s %12s %12s %10s\n", "region", "per", "wall ms", "wall/Mtri",
           "cpu ms", "cpu ms/Mtri", "cpu/assimp", "instr");
    for (int r = 0; r < NREGION; ++r) {
        tlbf_bench_figure f;
        tlbf_bench_figure_init(&f, region_names[r], r < FIT0 ? "mesh" : "fit");
        tlbf_bench_series_summary(&ser[r], &f);
        if (r == READ || r == MEASURE) f.peer = region_names[ASSIMP];
        if (tlbf_bench_add(&b, &f, &err)) return fail(&err);
        char c1[32], c2[32], c3[32];
        const int cg = b.mode == TLBF_BENCH_CALLGRIND;
        const double mtri = nt / 1e6;
        if (r < FIT0)
            snprintf(c1, sizeof c1, "%.1f", cpu_med[r] * 1000 / mtri);
        else
            c1[0] = '\0';
        if (r == READ || r == MEASURE)
            snprintf(c2, sizeof c2, "%.3f", cpu_med[r] / cpu_med[ASSIMP]);
        else
            c2[0] = '\0';
        char wall[32] = "";
        if (r < FIT0) snprintf(wall, sizeof wall, "%.1f", f.median_us / 1000 / mtri);
        printf("%-14s %6s %10.1f %12s %10.1f %12s %12s %10s\n", region_names[r], f.per,
               f.median_us / 1000, wall, cpu_med[r] * 1000, c1, c2,
               tlbf_bench_fmt_count(c3, cg ? f.callgrind_instructions : f.perf_instructions));
        json_t *o_r = json_object();
        json_object_set_new(o_r, "cpu_ms", json_real(cpu_med[r] * 1000));
        if (r < FIT0) {
            json_object_set_new(o_r, "cpu_ms_per_million_triangles",
                                json_real(cpu_med[r] * 1000 / mtri));
            if (isfinite(f.median_us))
                json_object_set_new(o_r, "wall_ms_per_million_triangles",
                                    json_real(f.median_us / 1000 / mtri));
        }
        if (r == READ || r == MEASURE)
            json_object_set_new(o_r, "cpu_ratio_to_assimp_import",
                                json_real(cpu_med[r] / cpu_med[ASSIMP]));
        json_object_set_new(par, region_names[r], o_r);
    }
    if (tlbf_bench_write(&b, o.out, &err)) return fail(&err);
    printf("wrote %s/bench_meshes.json\n", o.out);
    remove(stl);
    for (int r = 0; r < NREGION; ++r)
        tlbf_bench_series_free(&ser[r]);
    free(pts);
    free(cpu);
    tlbf_bench_close(&b);
    return 0;
}
