/* cmd_mesh.c - `tlbf mesh info MESH [--json] [--density RHO]`: what a bone
 * mesh is; and the dispatch to `mesh check`, `mesh fit` and `mesh attach`
 * (cli/mesh_tools.c) (docs/meshes.md). */
#include "cli.h"
#include "mesh_tools.h"
#include "tlbf_mesh.h"

#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void help(void)
{
    printf("usage: tlbf mesh info MESH [--json] [--density RHO]\n"
           "       tlbf mesh check MODEL [--density RHO] [--geometry-path DIR ...] [--json]\n"
           "       tlbf mesh fit MESH --shape SHAPE --region SPEC [--json] [--out FILE]\n"
           "       tlbf mesh attach MODEL --attachments FILE [--out OUT.json]\n"
           "(tlbf mesh check|fit|attach --help for those)\n"
           "\n"
           "Read a surface mesh (.vtp as OpenSim ships bones, or any format assimp reads:\n"
           "STL, OBJ, PLY, OFF, glTF, Collada, 3MF, ...) and measure it: triangles,\n"
           "vertices, whether the surface is closed and consistently oriented,\n"
           "degenerate and duplicate triangles, area, enclosed volume, centroid and\n"
           "bounding box, in the file's units. The volume of a surface that is not\n"
           "closed and oriented is only an estimate and is marked so (JSON: \"volume\"\n"
           "null, \"volume_estimate\" given).\n"
           "\n"
           "options:\n"
           "  --json          print the measurements as JSON (keys triangles, vertices,\n"
           "                  closed, oriented, area, volume, centroid, bbox_min,\n"
           "                  bbox_max, ...)\n"
           "  --density RHO   also the mass, mass centre and inertia about it (exact\n"
           "                  polyhedral integrals; RHO in kg per cubic file unit, e.g.\n"
           "                  1900 for bone in metres); needs a closed, oriented surface\n"
           "  --help          this text\n"
           "\n"
           "Exit status: 0 measured, 1 error (unreadable file, bad mesh), 2 usage.\n");
}

static json_t *vec3(const double v[3])
{
    json_t *a = json_array();
    for (int i = 0; i < 3; ++i)
        json_array_append_new(a, json_real(v[i]));
    return a;
}

static int print_json(const char *path, const tlbf_mesh_properties *p)
{
    json_t *o = json_object();
    json_object_set_new(o, "file", json_string(path));
    json_object_set_new(o, "triangles", json_integer(p->triangles));
    json_object_set_new(o, "vertices", json_integer(p->vertices));
    json_object_set_new(o, "closed", json_boolean(p->closed));
    json_object_set_new(o, "oriented", json_boolean(p->oriented));
    json_object_set_new(o, "degenerate_triangles", json_integer(p->degenerate_triangles));
    json_object_set_new(o, "duplicate_triangles", json_integer(p->duplicate_triangles));
    json_object_set_new(o, "boundary_edges", json_integer(p->boundary_edges));
    json_object_set_new(o, "nonmanifold_edges", json_integer(p->nonmanifold_edges));
    json_object_set_new(o, "misoriented_edges", json_integer(p->misoriented_edges));
    json_object_set_new(o, "area", json_real(p->area));
    json_object_set_new(o, "volume", p->volume_valid ? json_real(p->volume) : json_null());
    if (!p->volume_valid) json_object_set_new(o, "volume_estimate", json_real(p->volume));
    json_object_set_new(o, "centroid", vec3(p->centroid));
    json_object_set_new(o, "bbox_min", vec3(p->bbox_min));
    json_object_set_new(o, "bbox_max", vec3(p->bbox_max));
    if (p->density > 0) {
        json_object_set_new(o, "density", json_real(p->density));
        json_object_set_new(o, "mass", json_real(p->mass));
        json_object_set_new(o, "mass_center", vec3(p->mass_center));
        json_t *in = json_array();
        for (int k = 0; k < 6; ++k)
            json_array_append_new(in, json_real(p->inertia[k]));
        json_object_set_new(o, "inertia", in);
    }
    char *s = json_dumps(o, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
    json_decref(o);
    if (!s) return tlbf_cli_error("out of memory writing JSON");
    printf("%s\n", s);
    free(s);
    return TLBF_EXIT_OK;
}

static void print_text(const char *path, const tlbf_mesh_properties *p)
{
    printf("%s\n", path);
    printf("  triangles %d, vertices %d\n", p->triangles, p->vertices);
    printf("  closed %s, consistently oriented %s (%d boundary, %d non-manifold, %d misoriented "
           "edges)\n",
           p->closed ? "yes" : "no", p->oriented ? "yes" : "no", p->boundary_edges,
           p->nonmanifold_edges, p->misoriented_edges);
    printf("  degenerate triangles %d, duplicate triangles %d\n", p->degenerate_triangles,
           p->duplicate_triangles);
    printf("  area %.9g\n", p->area);
    if (p->volume_valid)
        printf("  volume %.9g\n", p->volume);
    else
        printf("  volume: not defined (the surface is not closed and oriented); divergence "
               "estimate %.9g\n",
               p->volume);
    printf("  centroid %.9g %.9g %.9g\n", p->centroid[0], p->centroid[1], p->centroid[2]);
    printf("  bounding box %.9g %.9g %.9g .. %.9g %.9g %.9g\n", p->bbox_min[0], p->bbox_min[1],
           p->bbox_min[2], p->bbox_max[0], p->bbox_max[1], p->bbox_max[2]);
    if (p->density > 0) {
        printf("  density %.9g: mass %.9g, mass centre %.9g %.9g %.9g\n", p->density, p->mass,
               p->mass_center[0], p->mass_center[1], p->mass_center[2]);
        printf("  inertia about the mass centre (Ixx Iyy Izz Ixy Ixz Iyz) %.9g %.9g %.9g %.9g "
               "%.9g %.9g\n",
               p->inertia[0], p->inertia[1], p->inertia[2], p->inertia[3], p->inertia[4],
               p->inertia[5]);
    }
}

int tlbf_cmd_mesh(int argc, char **argv)
{
    /* "mesh info ARGS" parses as "mesh ARGS", so messages and the --help
     * example stay the mesh command's */
    char *args[64];
    static const struct {
        const char *name, *full;
        int (*run)(int, char **);
    } tools[] = {{"check", "mesh check", tlbf_mesh_cmd_check},
                 {"fit", "mesh fit", tlbf_mesh_cmd_fit},
                 {"attach", "mesh attach", tlbf_mesh_cmd_attach}};
    for (size_t k = 0; argc >= 2 && argc - 1 <= 64 && k < sizeof tools / sizeof tools[0]; ++k)
        if (!strcmp(argv[1], tools[k].name)) {
            args[0] = (char *)tools[k].full;
            for (int i = 2; i < argc; ++i)
                args[i - 1] = argv[i];
            return tools[k].run(argc - 1, args);
        }
    if (argc >= 2 && strcmp(argv[1], "info") == 0 && argc - 1 <= 64) {
        args[0] = argv[0];
        for (int k = 2; k < argc; ++k)
            args[k - 1] = argv[k];
        --argc;
        argv = args;
    } else if (!(argc >= 2 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")))) {
        tlbf_cli_error("mesh needs a subcommand: info, check, fit or attach (tlbf mesh --help)");
        return TLBF_EXIT_USAGE;
    }
    tlbf_cli_option opts[] = {{"--json", 0, NULL}, {"--density", 1, NULL}};
    const char *pos[1];
    int npos = 0, rc;
    if (tlbf_cli_begin(argc, argv, opts, 2, pos, 1, 1, &npos, help,
                       "mesh info needs one MESH file (tlbf mesh --help)", &rc))
        return rc;
    double density = 0.0;
    if (opts[1].value) {
        if (tlbf_cli_double("--density", opts[1].value, &density)) return TLBF_EXIT_USAGE;
        if (!(density > 0)) {
            tlbf_cli_error("mesh: --density must be positive, not '%s'", opts[1].value);
            return TLBF_EXIT_USAGE;
        }
    }
    tlbf_mesh m;
    tlbf_error err;
    tlbf_error_clear(&err);
    if (tlbf_mesh_read(pos[0], &m, &err)) return tlbf_cli_report(&err);
    tlbf_mesh_properties p;
    rc = tlbf_mesh_measure(&m, density, &p, &err);
    tlbf_mesh_free(&m);
    if (rc) {
        tlbf_error_prefix(&err, "%s: ", pos[0]);
        return tlbf_cli_report(&err);
    }
    if (opts[0].value) return print_json(pos[0], &p);
    print_text(pos[0], &p);
    return TLBF_EXIT_OK;
}
