/* mesh_tools.c - `tlbf mesh check MODEL`, `tlbf mesh fit MESH` and `tlbf
 * mesh attach MODEL` over core/bones and meshes/ (docs/meshes.md). */
#include "mesh_tools.h"

#include "cli.h"
#include "load_model.h"
#include "tlbf_bones.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_GEOMETRY_PATHS 32
#define DENSITY_SOURCE "cortical bone, ICRP (NIST material composition data)"

int tlbf_mesh_cli_geometry_paths(int *argc, char **argv, const char **dirs, int max, int *n)
{
    static const char opt[] = "--geometry-path";
    const size_t len = sizeof opt - 1;
    int out = 1;
    *n = 0;
    for (int i = 1; i < *argc; ++i) {
        const char *a = argv[i], *value = NULL;
        if (!strcmp(a, opt)) {
            if (i + 1 >= *argc) {
                tlbf_cli_error("%s: option %s needs a value", argv[0], opt);
                return TLBF_EXIT_USAGE;
            }
            value = argv[++i];
        } else if (!strncmp(a, opt, len) && a[len] == '=')
            value = a + len + 1;
        if (!value) {
            argv[out++] = argv[i];
            continue;
        }
        if (*n >= max) {
            tlbf_cli_error("%s: more than %d --geometry-path folders", argv[0], max);
            return TLBF_EXIT_USAGE;
        }
        dirs[(*n)++] = value;
    }
    *argc = out;
    return 0;
}

static json_t *vec3(const double v[3])
{
    json_t *a = json_array();
    for (int i = 0; i < 3; ++i)
        json_array_append_new(a, json_real(v[i]));
    return a;
}

static const char *const shape_names[] = {"sphere", "cylinder", "ellipsoid", "torus"};

json_t *tlbf_mesh_fit_wrap_json(const tlbf_mesh_fit *f, const char *name, const char *body)
{
    json_t *o = json_object();
    json_object_set_new(o, "name", json_string(name));
    json_object_set_new(o, "type", json_string(shape_names[f->shape]));
    json_object_set_new(o, "body", json_string(body));
    switch (f->shape) {
    case TLBF_WRAP_SPHERE: json_object_set_new(o, "radius", json_real(f->radius)); break;
    case TLBF_WRAP_CYLINDER:
        json_object_set_new(o, "radius", json_real(f->radius));
        json_object_set_new(o, "length", json_real(f->length));
        break;
    case TLBF_WRAP_ELLIPSOID: json_object_set_new(o, "radii", vec3(f->radii)); break;
    case TLBF_WRAP_TORUS:
        json_object_set_new(o, "inner_radius", json_real(f->radius));
        json_object_set_new(o, "outer_radius", json_real(f->ring_radius));
        break;
    }
    json_object_set_new(o, "translation", vec3(f->center));
    json_object_set_new(o, "rotation_xyz", vec3(f->rotation_xyz));
    json_object_set_new(o, "quadrant", json_string("all"));
    json_object_set_new(o, "active", json_true());
    return o;
}

static int print_json_value(json_t *o, const char *out_path)
{
    char *s = json_dumps(o, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
    json_decref(o);
    if (!s) return tlbf_cli_error("out of memory writing JSON");
    int rc = TLBF_EXIT_OK;
    if (out_path) {
        FILE *f = fopen(out_path, "w");
        if (!f || fprintf(f, "%s\n", s) < 0 || fclose(f) != 0)
            rc = tlbf_cli_error("%s: cannot write", out_path);
    } else
        printf("%s\n", s);
    free(s);
    return rc;
}

/* --------------------------------------------------------------- check */

static void check_help(void)
{
    printf("usage: tlbf mesh check MODEL [--variant NAME] [--density RHO]\n"
           "                       [--geometry-path DIR ...] [--json]\n"
           "\n"
           "Find the bone meshes MODEL names as OpenSim does (the model's folder, its\n"
           "Geometry/ folder, then each --geometry-path DIR in turn; a note for each one\n"
           "not found, and for an STL/OBJ/PLY twin used in place of a missing .vtp),\n"
           "place them in their bodies' frames with the model's scale factors, and\n"
           "compare each body's mass, mass centre and inertia with those of its meshes\n"
           "at bone density (ratios body / mesh). Also lists the muscle path points\n"
           "that lie inside a bone.\n"
           "\n"
           "options:\n"
           "  --density RHO        kg/m^3 (default 1850: " DENSITY_SOURCE ")\n"
           "  --geometry-path DIR  a further folder to search (repeatable)\n"
           "  --variant NAME       the variant of a native model file\n"
           "  --json               the figures as JSON\n"
           "\n"
           "A mesh that is not closed and oriented gives estimates (marked *). The body\n"
           "carries muscle and skin as well as bone, so ratios above 1 are expected.\n"
           "Exit status: 0 checked, 1 error, 2 usage.\n");
}

static const char *name_of(const tlbf_model_desc *d, int body)
{
    return body >= 0 && body < d->n_bodies ? d->bodies[body].name : "?";
}

static void check_text(const tlbf_model_desc *d, double rho, const tlbf_bones *bones,
                       const tlbf_bone_check *c, int nc, const tlbf_bone_point *pts, int np)
{
    printf("%s: %d of %d meshes found; density %g kg/m^3 (%s)\n", d->source, bones->n_found,
           bones->n, rho, rho == TLBF_BONE_DENSITY ? DENSITY_SOURCE : "--density");
    printf("%-16s %6s %12s %12s %9s %9s %9s %9s %12s\n", "body", "meshes", "mesh mass", "body mass",
           "mass", "Ixx", "Iyy", "Izz", "|com - mesh");
    printf("%-16s %6s %12s %12s %9s %9s %9s %9s %12s\n", "", "", "kg", "kg", "ratio", "ratio",
           "ratio", "ratio", "com| m");
    for (int k = 0; k < nc; ++k)
        printf("%-16s %6d %11.5g%s %12.5g %9.4g %9.4g %9.4g %9.4g %12.4g\n", name_of(d, c[k].body),
               c[k].n_meshes, c[k].mesh_mass, c[k].estimate ? "*" : " ", d->bodies[c[k].body].mass,
               c[k].mass_ratio, c[k].inertia_ratio[0], c[k].inertia_ratio[1], c[k].inertia_ratio[2],
               c[k].mass_center_distance);
    int any = 0;
    for (int k = 0; k < nc; ++k)
        any |= c[k].estimate;
    if (any) printf("* estimate: a mesh of the body is not closed and oriented\n");
    int inside = 0;
    for (int k = 0; k < np; ++k)
        inside += pts[k].inside;
    printf("path points on bodies with meshes: %d, inside a bone: %d\n", np, inside);
    for (int k = 0; k < np; ++k)
        if (pts[k].inside)
            printf("  %s point %d '%s' on %s: inside (winding %.3f), %.4g m below the surface\n",
                   d->muscles[pts[k].muscle].name, pts[k].point + 1,
                   d->muscles[pts[k].muscle].points[pts[k].point].name, name_of(d, pts[k].body),
                   pts[k].winding, pts[k].distance);
}

static json_t *check_json(const tlbf_model_desc *d, double rho, const tlbf_bones *bones,
                          const tlbf_bone_check *c, int nc, const tlbf_bone_point *pts, int np)
{
    json_t *o = json_object(), *bodies = json_array(), *inside = json_array();
    json_object_set_new(o, "model", json_string(d->source));
    json_object_set_new(o, "density", json_real(rho));
    json_object_set_new(o, "density_source",
                        json_string(rho == TLBF_BONE_DENSITY ? DENSITY_SOURCE : "--density"));
    json_object_set_new(o, "meshes", json_integer(bones->n));
    json_object_set_new(o, "meshes_found", json_integer(bones->n_found));
    for (int k = 0; k < nc; ++k) {
        json_t *b = json_object();
        json_object_set_new(b, "body", json_string(name_of(d, c[k].body)));
        json_object_set_new(b, "meshes", json_integer(c[k].n_meshes));
        json_object_set_new(b, "estimate", json_boolean(c[k].estimate));
        json_object_set_new(b, "mesh_volume", json_real(c[k].mesh_volume));
        json_object_set_new(b, "mesh_mass", json_real(c[k].mesh_mass));
        json_object_set_new(b, "mesh_mass_center", vec3(c[k].mesh_mass_center));
        json_t *in = json_array();
        for (int i = 0; i < 6; ++i)
            json_array_append_new(in, json_real(c[k].mesh_inertia[i]));
        json_object_set_new(b, "mesh_inertia", in);
        json_object_set_new(b, "body_mass", json_real(d->bodies[c[k].body].mass));
        json_object_set_new(b, "mass_ratio",
                            isfinite(c[k].mass_ratio) ? json_real(c[k].mass_ratio) : json_null());
        json_t *ir = json_array();
        for (int i = 0; i < 3; ++i)
            json_array_append_new(ir,
                                  isfinite(c[k].inertia_ratio[i]) ? json_real(c[k].inertia_ratio[i])
                                                                  : json_null());
        json_object_set_new(b, "inertia_ratio", ir);
        json_object_set_new(b, "mass_center_distance", json_real(c[k].mass_center_distance));
        json_array_append_new(bodies, b);
    }
    json_object_set_new(o, "bodies", bodies);
    json_object_set_new(o, "path_points_checked", json_integer(np));
    for (int k = 0; k < np; ++k) {
        if (!pts[k].inside) continue;
        json_t *p = json_object();
        json_object_set_new(p, "muscle", json_string(d->muscles[pts[k].muscle].name));
        json_object_set_new(p, "point",
                            json_string(d->muscles[pts[k].muscle].points[pts[k].point].name));
        json_object_set_new(p, "body", json_string(name_of(d, pts[k].body)));
        json_object_set_new(p, "winding", json_real(pts[k].winding));
        json_object_set_new(p, "depth", json_real(pts[k].distance));
        json_array_append_new(inside, p);
    }
    json_object_set_new(o, "path_points_inside", inside);
    return o;
}

/* Read MODEL and its bones (notes printed); 0 or the exit code. */
static int load_bones(const char *path, const char *variant, const char *const *dirs, int nd,
                      tlbf_model_desc *d, tlbf_bones *bones)
{
    tlbf_error err = {0};
    if (tlbf_cli_read_model(path, variant, 0, 0, d, &err)) return tlbf_cli_report(&err);
    tlbf_notes notes = {0};
    int rc = tlbf_bones_load(d, dirs, nd, bones, &notes, &err);
    for (int i = 0; i < notes.count; ++i)
        tlbf_cli_note("%s", notes.lines[i]);
    tlbf_notes_free(&notes);
    if (rc) {
        tlbf_model_desc_free(d);
        return tlbf_cli_report(&err);
    }
    return 0;
}

int tlbf_mesh_cmd_check(int argc, char **argv)
{
    const char *dirs[MAX_GEOMETRY_PATHS];
    int nd = 0, rc;
    if ((rc = tlbf_mesh_cli_geometry_paths(&argc, argv, dirs, MAX_GEOMETRY_PATHS, &nd))) return rc;
    tlbf_cli_option o[] = {{"--json", 0, NULL}, {"--density", 1, NULL}, {"--variant", 1, NULL}};
    const char *pos[1];
    int npos = 0;
    if (tlbf_cli_begin(argc, argv, o, 3, pos, 1, 1, &npos, check_help,
                       "mesh check needs one MODEL file (tlbf mesh check --help)", &rc))
        return rc;
    double rho = TLBF_BONE_DENSITY;
    if (o[1].value && (tlbf_cli_double("--density", o[1].value, &rho) || !(rho > 0))) {
        tlbf_cli_error("mesh check: --density must be positive, not '%s'", o[1].value);
        return TLBF_EXIT_USAGE;
    }
    tlbf_model_desc d;
    tlbf_bones bones;
    if ((rc = load_bones(pos[0], o[2].value, dirs, nd, &d, &bones))) return rc;
    tlbf_bone_check *c = NULL;
    tlbf_bone_point *pts = NULL;
    int nc = 0, np = 0;
    tlbf_error err = {0};
    rc = tlbf_bones_check_inertia(&d, &bones, rho, &c, &nc, &err);
    if (!rc) rc = tlbf_bones_path_points(&d, &bones, &pts, &np, &err);
    if (rc)
        rc = tlbf_cli_report(&err);
    else if (o[0].value)
        rc = print_json_value(check_json(&d, rho, &bones, c, nc, pts, np), NULL);
    else
        check_text(&d, rho, &bones, c, nc, pts, np);
    free(c);
    free(pts);
    tlbf_bones_free(&bones);
    tlbf_model_desc_free(&d);
    return rc;
}

/* ----------------------------------------------------------------- fit */

static void fit_help(void)
{
    printf("usage: tlbf mesh fit MESH --shape sphere|cylinder|ellipsoid|torus --region SPEC\n"
           "                     [--landmarks FILE] [--body NAME] [--name NAME] [--json]\n"
           "                     [--out FILE]\n"
           "\n"
           "Fit a wrap surface to the vertices of MESH inside a region: robust least\n"
           "squares of the orthogonal distances (GSL's trust-region solver, Cauchy\n"
           "reweighting, so a neighbouring surface in the region counts little). Prints\n"
           "the surface, the residual (rms, robust sigma, largest distance, inliers)\n"
           "and the wrap object in the native model format, in the mesh's frame (the\n"
           "body frame for OpenSim's bones), ready for a model's \"wrap_objects\" or\n"
           "tlbf momentarms --fit-wraps.\n"
           "\n"
           "regions (mesh units, metres for OpenSim's bones):\n"
           "  all                              every vertex\n"
           "  box:XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX  the vertices inside the box\n"
           "  ball:X,Y,Z,R                     the vertices within R of X,Y,Z\n"
           "  near:NAME[+NAME...],R            within R of the named landmarks of\n"
           "                                   --landmarks FILE ({\"landmarks\": [{\"name\":\n"
           "                                   ..., \"location\": [x, y, z]}]})\n"
           "\n"
           "options:\n"
           "  --body NAME   the wrap object's body (default: the file's name without\n"
           "                its folder and extension)\n"
           "  --name NAME   the wrap object's name (default: <body>_<shape>_fit)\n"
           "  --json        print {\"wrap_objects\": [...], \"fit\": {...}}\n"
           "  --out FILE    also write {\"wrap_objects\": [...]} to FILE (--fit-wraps)\n"
           "\n"
           "Exit status: 0 fitted, 1 error (unreadable mesh, too few points in the\n"
           "region, NaN coordinates, no convergence), 2 usage.\n");
}

static int shape_from_name(const char *s)
{
    for (int k = 0; k < 4; ++k)
        if (!strcmp(s, shape_names[k])) return k;
    return -1;
}

static json_t *fit_figures(const tlbf_mesh_fit *f, const char *region)
{
    json_t *o = json_object();
    json_object_set_new(o, "region", json_string(region));
    json_object_set_new(o, "points", json_integer(f->n_points));
    json_object_set_new(o, "inliers", json_integer(f->n_inliers));
    json_object_set_new(o, "rms", json_real(f->rms));
    json_object_set_new(o, "inlier_rms", json_real(f->inlier_rms));
    json_object_set_new(o, "sigma", json_real(f->sigma));
    json_object_set_new(o, "max_distance", json_real(f->max_distance));
    json_object_set_new(o, "rounds", json_integer(f->iterations));
    json_object_set_new(o, "settled", json_boolean(f->settled));
    return o;
}

/* The default body: the file name without folder and extension. */
static void stem_of(const char *path, char *out, size_t size)
{
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    snprintf(out, size, "%s", base);
    char *dot = strrchr(out, '.');
    if (dot && dot != out) *dot = '\0';
}

static void fit_text(const char *path, const tlbf_mesh_fit *f, const char *region, json_t *wrap)
{
    printf("%s: %s fitted to %d vertices of region %s\n", path, shape_names[f->shape], f->n_points,
           region);
    printf("  centre %.6g %.6g %.6g, rotation_xyz %.6g %.6g %.6g\n", f->center[0], f->center[1],
           f->center[2], f->rotation_xyz[0], f->rotation_xyz[1], f->rotation_xyz[2]);
    if (f->shape == TLBF_WRAP_ELLIPSOID)
        printf("  semi-axes %.6g %.6g %.6g\n", f->radii[0], f->radii[1], f->radii[2]);
    else if (f->shape == TLBF_WRAP_TORUS)
        printf("  ring (outer) radius %.6g, tube (inner) radius %.6g\n", f->ring_radius, f->radius);
    else
        printf("  radius %.6g%s", f->radius, f->shape == TLBF_WRAP_CYLINDER ? "" : "\n");
    if (f->shape == TLBF_WRAP_CYLINDER) printf(", length %.6g (the inliers' extent)\n", f->length);
    printf("  residual: rms %.4g, robust sigma %.4g, inliers (|d| <= 3 sigma) %d of %d with rms "
           "%.4g, largest |d| %.4g; %d reweighting rounds\n",
           f->rms, f->sigma, f->n_inliers, f->n_points, f->inlier_rms, f->max_distance,
           f->iterations);
    if (!f->settled)
        printf("  note: the robust weights had not settled after %d rounds (few points, or "
               "the region is no %s): the surface is the last round's\n",
               f->iterations - 1, shape_names[f->shape]);
    char *s = json_dumps(wrap, JSON_INDENT(2) | JSON_REAL_PRECISION(9));
    if (s) printf("wrap object:\n%s\n", s);
    free(s);
}

/* The region's points of the mesh, or an exit code. */
static int region_points(const char *mesh_path, const char *spec, const char *landmarks,
                         double **pts, int *n)
{
    tlbf_error err = {0};
    tlbf_mesh_landmark *lm = NULL;
    int nlm = 0;
    if (landmarks && tlbf_mesh_landmarks_read(landmarks, &lm, &nlm, &err))
        return tlbf_cli_report(&err);
    tlbf_mesh_region region;
    int rc = tlbf_mesh_region_parse(spec, lm, nlm, &region, &err);
    tlbf_mesh_landmarks_free(lm, nlm);
    if (rc) return tlbf_cli_report(&err);
    tlbf_mesh m;
    if (tlbf_mesh_read(mesh_path, &m, &err)) return tlbf_cli_report(&err);
    rc = tlbf_mesh_region_points(&m, &region, pts, n, &err);
    tlbf_mesh_free(&m);
    if (rc) {
        tlbf_error_prefix(&err, "%s: ", mesh_path);
        return tlbf_cli_report(&err);
    }
    return 0;
}

int tlbf_mesh_cmd_fit(int argc, char **argv)
{
    enum { SHAPE, REGION, LANDMARKS, BODY, NAME, JSON, OUT, N_OPT };
    tlbf_cli_option o[] = {{"--shape", 1, NULL}, {"--region", 1, NULL}, {"--landmarks", 1, NULL},
                           {"--body", 1, NULL},  {"--name", 1, NULL},   {"--json", 0, NULL},
                           {"--out", 1, NULL}};
    const char *pos[1];
    int npos = 0, rc;
    if (tlbf_cli_begin(argc, argv, o, N_OPT, pos, 1, 1, &npos, fit_help,
                       "mesh fit needs one MESH file (tlbf mesh fit --help)", &rc))
        return rc;
    const int shape = o[SHAPE].value ? shape_from_name(o[SHAPE].value) : -1;
    if (shape < 0) {
        tlbf_cli_error("mesh fit: --shape must be sphere, cylinder, ellipsoid or torus%s%s%s",
                       o[SHAPE].value ? ", not '" : "", o[SHAPE].value ? o[SHAPE].value : "",
                       o[SHAPE].value ? "'" : "");
        return TLBF_EXIT_USAGE;
    }
    if (!o[REGION].value) {
        tlbf_cli_error("mesh fit: --region SPEC is needed (all, box:..., ball:..., near:...)");
        return TLBF_EXIT_USAGE;
    }
    double *pts = NULL;
    int n = 0;
    if ((rc = region_points(pos[0], o[REGION].value, o[LANDMARKS].value, &pts, &n))) return rc;
    tlbf_mesh_fit f;
    tlbf_error err = {0};
    rc = tlbf_mesh_fit_shape(pts, n, (tlbf_wrap_type)shape, &f, &err);
    free(pts);
    if (rc) {
        tlbf_error_prefix(&err, "%s: region '%s': ", pos[0], o[REGION].value);
        return tlbf_cli_report(&err);
    }
    char body[256], name[512];
    stem_of(pos[0], body, sizeof body);
    if (o[BODY].value) snprintf(body, sizeof body, "%s", o[BODY].value);
    snprintf(name, sizeof name, "%s_%s_fit", body, shape_names[shape]);
    if (o[NAME].value) snprintf(name, sizeof name, "%s", o[NAME].value);
    json_t *wrap = tlbf_mesh_fit_wrap_json(&f, name, body);
    if (o[OUT].value) {
        json_t *file = json_object(), *arr = json_array();
        json_array_append(arr, wrap);
        json_object_set_new(file, "wrap_objects", arr);
        json_object_set_new(file, "_fit", fit_figures(&f, o[REGION].value));
        if ((rc = print_json_value(file, o[OUT].value))) {
            json_decref(wrap);
            return rc;
        }
    }
    if (o[JSON].value) {
        json_t *all = json_object(), *arr = json_array();
        json_array_append_new(arr, wrap);
        json_object_set_new(all, "wrap_objects", arr);
        json_object_set_new(all, "fit", fit_figures(&f, o[REGION].value));
        return print_json_value(all, NULL);
    }
    fit_text(pos[0], &f, o[REGION].value, wrap);
    json_decref(wrap);
    return TLBF_EXIT_OK;
}

/* -------------------------------------------------------------- attach */

static void attach_help(void)
{
    printf("usage: tlbf mesh attach MODEL --attachments FILE [--out OUT.json]\n"
           "                        [--variant NAME] [--geometry-path DIR ...]\n"
           "\n"
           "Carry muscle origins and insertions picked on the bone meshes into the\n"
           "model: each entry of FILE's \"attachments\" ({\"muscle\": M, \"point\":\n"
           "\"origin\" | \"insertion\" | NAME, \"body\": B (optional), \"location\":\n"
           "[x, y, z] or \"landmark\": NAME of the file's \"landmarks\"}) is snapped to\n"
           "the closest point of the body's meshes (found as tlbf mesh check finds\n"
           "them) and becomes that path point's body and location. Prints how far each\n"
           "point moved, then the path points that lie inside a bone; --out writes the\n"
           "model in the native format.\n"
           "\n"
           "Exit status: 0 placed, 1 error (a muscle, point, body or landmark that is\n"
           "not there, a body without a mesh), 2 usage.\n");
}

int tlbf_mesh_cmd_attach(int argc, char **argv)
{
    const char *dirs[MAX_GEOMETRY_PATHS];
    int nd = 0, rc;
    if ((rc = tlbf_mesh_cli_geometry_paths(&argc, argv, dirs, MAX_GEOMETRY_PATHS, &nd))) return rc;
    tlbf_cli_option o[] = {{"--attachments", 1, NULL}, {"--out", 1, NULL}, {"--variant", 1, NULL}};
    const char *pos[1];
    int npos = 0;
    if (tlbf_cli_begin(argc, argv, o, 3, pos, 1, 1, &npos, attach_help,
                       "mesh attach needs one MODEL file (tlbf mesh attach --help)", &rc))
        return rc;
    if (!o[0].value) {
        tlbf_cli_error("mesh attach: --attachments FILE is needed");
        return TLBF_EXIT_USAGE;
    }
    tlbf_model_desc d;
    tlbf_bones bones;
    if ((rc = load_bones(pos[0], o[2].value, dirs, nd, &d, &bones))) return rc;
    tlbf_bone_attachment *a = NULL;
    tlbf_bone_point *pts = NULL;
    int na = 0, np = 0;
    tlbf_error err = {0};
    rc = tlbf_bones_attach(&d, &bones, o[0].value, &a, &na, &err);
    if (!rc) rc = tlbf_bones_path_points(&d, &bones, &pts, &np, &err);
    if (!rc && o[1].value) rc = tlbf_model_write_json(&d, o[1].value, &err);
    if (rc)
        rc = tlbf_cli_report(&err);
    else {
        for (int k = 0; k < na; ++k)
            printf("%s point %d '%s' on %s: moved %.4g m to %.6g %.6g %.6g\n",
                   d.muscles[a[k].muscle].name, a[k].point + 1,
                   d.muscles[a[k].muscle].points[a[k].point].name, name_of(&d, a[k].body),
                   a[k].moved, a[k].snapped[0], a[k].snapped[1], a[k].snapped[2]);
        int inside = 0;
        for (int k = 0; k < np; ++k)
            if (pts[k].inside) {
                ++inside;
                printf("inside a bone: %s point %d '%s' on %s (winding %.3f, %.4g m deep)\n",
                       d.muscles[pts[k].muscle].name, pts[k].point + 1,
                       d.muscles[pts[k].muscle].points[pts[k].point].name, name_of(&d, pts[k].body),
                       pts[k].winding, pts[k].distance);
            }
        printf("%d attachment%s placed; %d of %d path points on bones lie inside one\n", na,
               na == 1 ? "" : "s", inside, np);
        if (o[1].value) printf("model written to %s\n", o[1].value);
    }
    free(a);
    free(pts);
    tlbf_bones_free(&bones);
    tlbf_model_desc_free(&d);
    return rc;
}
