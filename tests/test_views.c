/* test_views.c - the scene is the solver's data (docs/views.md): the glTF
 * tlbf writes, read back with jansson, holds the bridge's body poses to
 * 1e-12 and muscle lines whose lengths are the path engine's to 1e-6 m at
 * three poses of the shipped shoulder; a motion becomes an animation;
 * rendering gives a picture of the requested size in which the humerus moves
 * with the elevation; bad input gives clear messages. */
#define _POSIX_C_SOURCE 200809L
#include <jansson.h>
#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "tlbf_test_util.h"
#include "tlbf_views.h"

/* LeakSanitizer's hook (sanitizer builds), as core/io/plot.c has it for the
 * programs that link it (this test does not): OSMesa keeps its framebuffers
 * in a list of its own until exit. */
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void)
{
    return "leak:libOSMesa.so\n";
}

typedef struct fixture {
    tlbf_model_desc desc;
    tlbf_system *sys;
    tlbf_state *st;
} fixture;

static void load(fixture *f, const char *path, const char *variant)
{
    tlbf_error err = {0};
    memset(f, 0, sizeof *f);
    int rc = tlbf_model_read(path, variant, NULL, &f->desc, NULL, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    rc = tlbf_system_build(&f->desc, &f->sys, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    assert_int_equal(tlbf_state_create(f->sys, &f->st, &err), 0);
}

static void unload(fixture *f)
{
    tlbf_state_free(f->st);
    tlbf_system_free(f->sys);
    tlbf_model_desc_free(&f->desc);
}

/* Set named coordinates (radians) and assemble the dependents. */
static void pose(fixture *f, int n, const char *const *names, const double *values)
{
    tlbf_error err = {0};
    double q[64];
    assert_true(tlbf_system_n(f->sys) <= 64);
    tlbf_state_get_q(f->sys, f->st, q);
    for (int k = 0; k < n; ++k) {
        int i = tlbf_system_find_coordinate(f->sys, names[k]);
        assert_true(i >= 0);
        q[i] = values[k];
    }
    assert_int_equal(tlbf_state_set_q(f->sys, f->st, q, &err), 0);
    assert_int_equal(tlbf_state_assemble(f->sys, f->st, &err), 0);
}

static json_t *node_named(json_t *root, const char *name)
{
    size_t i;
    json_t *n;
    json_array_foreach(json_object_get(root, "nodes"), i, n)
    {
        const char *s = json_string_value(json_object_get(n, "name"));
        if (s && !strcmp(s, name)) return n;
    }
    return NULL;
}

/* The rotation of a glTF unit quaternion (x, y, z, w), column-major. */
static void quat_to_R(const double q[4], double R[9])
{
    const double x = q[0], y = q[1], z = q[2], w = q[3];
    R[0] = 1 - 2 * (y * y + z * z), R[3] = 2 * (x * y - z * w), R[6] = 2 * (x * z + y * w);
    R[1] = 2 * (x * y + z * w), R[4] = 1 - 2 * (x * x + z * z), R[7] = 2 * (y * z - x * w);
    R[2] = 2 * (x * z - y * w), R[5] = 2 * (y * z + x * w), R[8] = 1 - 2 * (x * x + y * y);
}

/* The accessor's floats or indices as doubles (count * components). */
static double *accessor_values(json_t *root, const unsigned char *bin, size_t bin_size, int index,
                               int *count, int *components)
{
    json_t *a = json_array_get(json_object_get(root, "accessors"), (size_t)index);
    json_t *bv = json_array_get(json_object_get(root, "bufferViews"),
                                (size_t)json_integer_value(json_object_get(a, "bufferView")));
    const char *type = json_string_value(json_object_get(a, "type"));
    const int ncomp = !strcmp(type, "VEC3") ? 3 : 1;
    const int ctype = (int)json_integer_value(json_object_get(a, "componentType"));
    const size_t csize = ctype == 5126 || ctype == 5125 ? 4 : ctype == 5123 ? 2 : 1;
    const size_t off = (size_t)json_integer_value(json_object_get(bv, "byteOffset")) +
        (size_t)json_integer_value(json_object_get(a, "byteOffset"));
    size_t stride = (size_t)json_integer_value(json_object_get(bv, "byteStride"));
    if (!stride) stride = csize * ncomp;
    *count = (int)json_integer_value(json_object_get(a, "count"));
    *components = ncomp;
    double *out = calloc((size_t)*count * ncomp + 1, sizeof *out);
    assert_non_null(out);
    for (int k = 0; k < *count; ++k)
        for (int c = 0; c < ncomp; ++c) {
            const size_t at = off + (size_t)k * stride + (size_t)c * csize;
            assert_true(at + csize <= bin_size);
            if (ctype == 5126) {
                float v;
                memcpy(&v, bin + at, 4);
                out[k * ncomp + c] = v;
            } else if (ctype == 5125) {
                uint32_t v;
                memcpy(&v, bin + at, 4);
                out[k * ncomp + c] = v;
            } else if (ctype == 5123) {
                uint16_t v;
                memcpy(&v, bin + at, 2);
                out[k * ncomp + c] = v;
            } else {
                out[k * ncomp + c] = bin[at];
            }
        }
    return out;
}

/* Length of the line mesh of node `name`: the sum over its segments. */
static double line_length(json_t *root, const unsigned char *bin, size_t bin_size, const char *name)
{
    json_t *n = node_named(root, name);
    assert_non_null(n);
    json_t *mesh = json_array_get(json_object_get(root, "meshes"),
                                  (size_t)json_integer_value(json_object_get(n, "mesh")));
    json_t *prim = json_array_get(json_object_get(mesh, "primitives"), 0);
    assert_int_equal(json_integer_value(json_object_get(prim, "mode")), 1); /* LINES */
    int nv, nc, ni, nic;
    double *v = accessor_values(
        root, bin, bin_size,
        (int)json_integer_value(json_object_get(json_object_get(prim, "attributes"), "POSITION")),
        &nv, &nc);
    double *idx = accessor_values(
        root, bin, bin_size, (int)json_integer_value(json_object_get(prim, "indices")), &ni, &nic);
    assert_int_equal(nc, 3);
    double len = 0;
    for (int k = 0; k + 1 < ni; k += 2) {
        const double *a = v + 3 * (int)idx[k], *b = v + 3 * (int)idx[k + 1];
        len += sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                    (a[2] - b[2]) * (a[2] - b[2]));
    }
    free(v);
    free(idx);
    return len;
}

static unsigned char *read_all(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *d = malloc((size_t)n + 1);
    assert_non_null(d);
    assert_int_equal(fread(d, 1, (size_t)n, f), (size_t)n);
    fclose(f);
    *size = (size_t)n;
    return d;
}

/* Poses and lengths of the written glTF against the bridge and the engine
 * evaluated apart (a muscle set of its own, default arc sampling). */
static void check_gltf(fixture *f, json_t *root, const unsigned char *bin, size_t bin_size,
                       double *worst_pose, double *worst_length)
{
    tlbf_error err = {0};
    for (int b = 0; b < f->desc.n_bodies; ++b) {
        json_t *n = node_named(root, f->desc.bodies[b].name);
        assert_non_null(n);
        double q[4], p[3], R[9];
        for (int k = 0; k < 4; ++k)
            q[k] = json_number_value(json_array_get(json_object_get(n, "rotation"), (size_t)k));
        for (int k = 0; k < 3; ++k)
            p[k] = json_number_value(json_array_get(json_object_get(n, "translation"), (size_t)k));
        quat_to_R(q, R);
        tlbf_sb_transform X;
        assert_int_equal(tlbf_body_pose(f->sys, f->st, b, &X, &err), 0);
        for (int k = 0; k < 9; ++k)
            *worst_pose = fmax(*worst_pose, fabs(R[k] - X.R[k]));
        for (int k = 0; k < 3; ++k)
            *worst_pose = fmax(*worst_pose, fabs(p[k] - X.p[k]));
    }
    tlbf_muscle_set *ms = NULL;
    assert_int_equal(tlbf_muscle_set_create(f->sys, TLBF_PATHS_ANALYTIC, &ms, &err), 0);
    const int r = tlbf_muscle_set_count(ms);
    double *len = calloc((size_t)r, sizeof *len);
    assert_int_equal(tlbf_muscle_paths(ms, f->st, len, NULL, NULL, &err), 0);
    for (int i = 0; i < r; ++i) {
        const double drawn = line_length(root, bin, bin_size, tlbf_muscle_set_desc(ms, i)->name);
        *worst_length = fmax(*worst_length, fabs(drawn - len[i]));
        assert_near(drawn, len[i], 1e-6);
    }
    free(len);
    tlbf_muscle_set_free(ms);
}

static void export_and_check(fixture *f, const char *path, int binary, double *wp, double *wl)
{
    tlbf_error err = {0};
    tlbf_scene *sc = NULL;
    tlbf_scene_options so = {.no_meshes = 1};
    assert_int_equal(tlbf_scene_create(f->sys, &so, &sc, NULL, &err), 0);
    assert_int_equal(tlbf_scene_add_state(sc, f->st, NULL, &err), 0);
    int rc = tlbf_scene_export(sc, path, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    tlbf_scene_free(sc);
    size_t size;
    unsigned char *data = read_all(path, &size);
    json_error_t je;
    json_t *root;
    unsigned char *bin;
    size_t bin_size;
    if (binary) { /* GLB: header, JSON chunk, BIN chunk */
        uint32_t jlen, blen;
        memcpy(&jlen, data + 12, 4);
        root = json_loadb((const char *)data + 20, jlen, 0, &je);
        memcpy(&blen, data + 20 + jlen, 4);
        bin = data + 28 + jlen;
        bin_size = blen;
    } else {
        root = json_loadb((const char *)data, size, 0, &je);
        assert_non_null(root);
        char bpath[4200];
        const char *uri = json_string_value(
            json_object_get(json_array_get(json_object_get(root, "buffers"), 0), "uri"));
        snprintf(bpath, sizeof bpath, "%s", path);
        char *slash = strrchr(bpath, '/');
        snprintf(slash + 1, sizeof bpath - (size_t)(slash + 1 - bpath), "%s", uri);
        bin = read_all(bpath, &bin_size);
    }
    assert_non_null(root);
    check_gltf(f, root, bin, bin_size, wp, wl);
    json_decref(root);
    if (!binary) free(bin);
    free(data);
}

static void test_gltf_is_the_solvers_data(void **state)
{
    (void)state;
    fixture f;
    load(&f, tlbf_test_source("models/shoulder_desapio13.json"), "constrained");
    static const char *const names[] = {"elv_angle", "shoulder_elv", "shoulder_rot",
                                        "elbow_flexion"};
    static const double poses[3][4] = {{0, 0, 0, 0}, {0.4, 0.9, -0.3, 0.6}, {1.0, 1.6, -0.8, 1.4}};
    double worst_pose = 0, worst_length = 0;
    for (int k = 0; k < 3; ++k) {
        pose(&f, 4, names, poses[k]);
        char path[4200];
        snprintf(path, sizeof path, "%s/pose%d.%s", tlbf_test_tmpdir(), k, k == 1 ? "glb" : "gltf");
        export_and_check(&f, path, k == 1, &worst_pose, &worst_length);
    }
    print_message("3 poses: body transforms within %.2g of the bridge's, muscle line lengths "
                  "within %.2g m of the engine's\n",
                  worst_pose, worst_length);
    assert_below(worst_pose, 1e-12);
    assert_below(worst_length, 1e-6);
    unload(&f);
}

/* A 1 s motion at 30 fps: 31 frames, an animation whose body keys follow
 * the frames (assimp's single precision) and whose groups switch on in turn. */
static void test_motion_animation(void **state)
{
    (void)state;
    fixture f;
    load(&f, tlbf_test_source("models/shoulder_desapio13.json"), "simple");
    tlbf_error err = {0};
    const char *labels[] = {"shoulder_elv", "elbow_flexion"};
    tlbf_table t;
    assert_int_equal(tlbf_table_init(&t, "motion", 2, labels, 0, &err), 0);
    for (int k = 0; k <= 10; ++k) {
        const double row[2] = {0.15 * k, 0.1 * k};
        assert_int_equal(tlbf_table_append(&t, 0.1 * k, row, &err), 0);
    }
    tlbf_scene *sc = NULL;
    tlbf_scene_options so = {.no_meshes = 1, .arc_samples = 32};
    tlbf_notes notes = {0};
    assert_int_equal(tlbf_scene_create(f.sys, &so, &sc, NULL, &err), 0);
    int rc = tlbf_scene_add_motion(sc, &t, "motion.sto", 30.0, NULL, NULL, &notes, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    assert_int_equal(sc->n_frames, 31);
    /* frame 15 is t = 0.5: halfway between rows 5 and 5 exactly */
    const char *names[] = {"shoulder_elv", "elbow_flexion"};
    const double q15[] = {0.75, 0.5};
    pose(&f, 2, names, q15);
    tlbf_sb_transform X;
    const int hum = tlbf_model_find_body(&f.desc, "humerus");
    assert_int_equal(tlbf_body_pose(f.sys, f.st, hum, &X, &err), 0);
    for (int k = 0; k < 3; ++k)
        assert_near(sc->frames[15].body_pose[hum].p[k], X.p[k], 1e-12);
    char path[4200];
    snprintf(path, sizeof path, "%s/motion.gltf", tlbf_test_tmpdir());
    assert_int_equal(tlbf_scene_export(sc, path, &err), 0);
    json_error_t je;
    json_t *root = json_load_file(path, 0, &je);
    assert_non_null(root);
    json_t *anim = json_array_get(json_object_get(root, "animations"), 0);
    assert_non_null(anim);
    /* per body a translation and a rotation channel, per frame group a scale one */
    const size_t channels = json_array_size(json_object_get(anim, "channels"));
    print_message("animation: %zu channels for %d bodies and %d frames\n", channels,
                  f.desc.n_bodies, sc->n_frames);
    assert_int_equal(channels, 2 * (size_t)f.desc.n_bodies + (size_t)sc->n_frames);
    assert_non_null(node_named(root, "frame30"));
    assert_non_null(node_named(root, "muscles@30"));
    json_decref(root);
    tlbf_notes_free(&notes);
    tlbf_scene_free(sc);
    tlbf_table_free(&t);
    unload(&f);
}

static void test_bad_input(void **state)
{
    (void)state;
    fixture f;
    load(&f, tlbf_test_source("models/shoulder_desapio13.json"), "constrained");
    tlbf_error err = {0};
    /* a motion for another model (arm26's coordinates) */
    const char *labels[] = {"r_shoulder_elev", "r_elbow_flex"};
    tlbf_table t;
    assert_int_equal(tlbf_table_init(&t, "arm26", 2, labels, 1, &err), 0);
    const double row[2] = {10, 20};
    assert_int_equal(tlbf_table_append(&t, 0, row, &err), 0);
    tlbf_scene *sc = NULL;
    tlbf_scene_options so = {.no_meshes = 1, .arc_samples = 16};
    assert_int_equal(tlbf_scene_create(f.sys, &so, &sc, NULL, &err), 0);
    assert_int_equal(tlbf_scene_add_motion(sc, &t, "arm26.mot", 60, NULL, NULL, NULL, &err),
                     TLBF_EINVAL);
    assert_string_equal(err.message,
                        "arm26.mot: none of its columns (r_shoulder_elev, "
                        "r_elbow_flex) is a coordinate of model 'shoulder_desapio13': "
                        "a motion for another model?");
    /* an output that cannot be written */
    assert_int_equal(tlbf_scene_add_state(sc, f.st, NULL, &err), 0);
    assert_int_equal(tlbf_scene_export(sc, "/nonexistent-dir/scene.gltf", &err), TLBF_EIO);
    assert_string_equal(err.message,
                        "/nonexistent-dir/scene.gltf: cannot write: No such file or directory");
    assert_int_equal(tlbf_scene_export(sc, "scene.fbx", &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "scene.fbx: unknown scene format (give .gltf, .glb, .obj or "
                        ".ply)");
    const unsigned char px[4 * 16 * 16] = {0};
    assert_int_equal(tlbf_png_write("/nonexistent-dir/a.png", 16, 16, px, &err), TLBF_EIO);
    assert_non_null(strstr(err.message, "/nonexistent-dir/a.png: cannot write the PNG"));
    tlbf_scene_free(sc);
    tlbf_table_free(&t);
    /* a mesh the model names that is not there: drawn without, with a note */
    assert_int_equal(tlbf_model_add_mesh(&f.desc, "no_such_bone.vtp",
                                         tlbf_model_find_body(&f.desc, "humerus"), &err),
                     0);
    tlbf_system *sys2 = NULL;
    assert_int_equal(tlbf_system_build(&f.desc, &sys2, &err), 0);
    tlbf_notes notes = {0};
    tlbf_scene_options so2 = {.arc_samples = 16};
    assert_int_equal(tlbf_scene_create(sys2, &so2, &sc, &notes, &err), 0);
    assert_int_equal(sc->n_bones, 0);
    assert_int_equal(notes.count, 1);
    assert_non_null(strstr(notes.lines[0], "mesh 'no_such_bone.vtp' of body 'humerus' not found"));
    assert_non_null(strstr(notes.lines[0], "drawn without it"));
    tlbf_notes_free(&notes);
    tlbf_scene_free(sc);
    tlbf_system_free(sys2);
    unload(&f);
}

/* The commands print the same messages as `tlbf: error: ...` and exit 1. */
static void test_cli_bad_input(void **state)
{
    (void)state;
    char args[8192], motion[4200], *out = NULL, *eout = NULL;
    const char *model = tlbf_test_source("models/shoulder_desapio13.json");
    snprintf(args, sizeof args, "render '%s' --no-meshes --size 64x48 --out /nonexistent-dir/x.png",
             model);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &eout), 1);
    assert_non_null(strstr(eout, "tlbf: error: /nonexistent-dir/x.png: cannot write the PNG"));
    free(out), free(eout);
    snprintf(motion, sizeof motion, "%s/arm26.mot", tlbf_test_tmpdir());
    FILE *f = fopen(motion, "w");
    assert_non_null(f);
    fprintf(f,
            "arm26\nversion=1\nnRows=1\nnColumns=3\ninDegrees=yes\nendheader\n"
            "time\tr_shoulder_elev\tr_elbow_flex\n0\t10\t20\n");
    fclose(f);
    snprintf(args, sizeof args, "scene '%s' --motion '%s' --out '%s/x.glb'", model, motion,
             tlbf_test_tmpdir());
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &eout), 1);
    char expect[4400];
    snprintf(expect, sizeof expect,
             "tlbf: error: %s: none of its columns (r_shoulder_elev, r_elbow_flex) is a "
             "coordinate of model 'shoulder_desapio13': a motion for another model?",
             motion);
    assert_non_null(strstr(eout, expect));
    free(out), free(eout);
    snprintf(args, sizeof args, "view '%s' --out /nonexistent-dir/page", model);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &eout), 1);
    assert_non_null(strstr(eout,
                           "tlbf: error: --out /nonexistent-dir/page: cannot create the "
                           "folder: No such file or directory"));
    free(out), free(eout);
    snprintf(args, sizeof args, "render '%s' --view back --out x.png", model);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &eout), 2);
    assert_non_null(strstr(eout, "tlbf: error: --view: 'back' is not front, side, top or iso"));
    free(out), free(eout);
}

/* --------------------------------------------------------- rendering */

static void png_size(const char *path, int *w, int *h)
{
    png_image img;
    memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    assert_true(png_image_begin_read_from_file(&img, path));
    *w = (int)img.width, *h = (int)img.height;
    png_image_free(&img);
}

/* Pixels that differ from the top-left (background) pixel; the mask's centroid. */
static double covered(const unsigned char *rgba, int w, int h, double c[2])
{
    long n = 0;
    double sx = 0, sy = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const unsigned char *p = rgba + 4 * ((size_t)y * w + x);
            if (abs(p[0] - rgba[0]) + abs(p[1] - rgba[1]) + abs(p[2] - rgba[2]) > 30)
                ++n, sx += x, sy += y;
        }
    if (c) c[0] = n ? sx / n : NAN, c[1] = n ? sy / n : NAN;
    return (double)n / ((double)w * h);
}

static void render_model(const char *model, const char *variant, const char *name,
                         const tlbf_scene_options *so, tlbf_view_dir view, const char *humerus,
                         const char *elev, double elev_to)
{
    fixture f;
    load(&f, model, variant);
    tlbf_error err = {0};
    tlbf_scene *sc = NULL;
    tlbf_notes notes = {0};
    assert_int_equal(tlbf_scene_create(f.sys, so, &sc, &notes, &err), 0);
    tlbf_notes_free(&notes);
    assert_true(sc->n_bones > 0);
    assert_int_equal(tlbf_scene_add_state(sc, f.st, NULL, &err), 0);
    pose(&f, 1, &elev, &elev_to);
    assert_int_equal(tlbf_scene_add_state(sc, f.st, NULL, &err), 0);
    const int w = 480, h = 360;
    unsigned char *img = malloc((size_t)w * h * 4), *mask[2];
    double lo[3], hi[3], box[6];
    tlbf_scene_bounds(sc, 0, lo, hi);
    tlbf_scene_bounds(sc, 1, box, box + 3);
    for (int i = 0; i < 3; ++i)
        box[i] = fmin(box[i], lo[i]), box[3 + i] = fmax(box[3 + i], hi[i]);
    char path[4200];
    mkdir(TLBF_BINARY_DIR "/demo", 0755);
    for (int k = 0; k < 2; ++k) {
        tlbf_render_options ro = {
            .width = w, .height = h, .view = view, .frame = k, .fit_box = box};
        assert_int_equal(tlbf_scene_render(sc, &ro, img, &err), 0);
        snprintf(path, sizeof path, "%s/demo/test_views_%s_%d.png", TLBF_BINARY_DIR, name, k);
        assert_int_equal(tlbf_png_write(path, w, h, img, &err), 0);
        int pw, ph;
        png_size(path, &pw, &ph);
        assert_int_equal(pw, w);
        assert_int_equal(ph, h);
        const double cover = covered(img, w, h, NULL);
        print_message("%s frame %d: %.1f%% of the pixels drawn (%s)\n", name, k, 100 * cover, path);
        assert_true(cover > 0.02);
        mask[k] = malloc((size_t)w * h * 4);
        ro.mask_body = humerus;
        assert_int_equal(tlbf_scene_render(sc, &ro, mask[k], &err), 0);
    }
    double c0[2], c1[2];
    const double m0 = covered(mask[0], w, h, c0), m1 = covered(mask[1], w, h, c1);
    const double moved = hypot(c1[0] - c0[0], c1[1] - c0[1]);
    print_message("%s: humerus mask %.2f%% / %.2f%% of the pixels, centroid moved %.1f px\n", name,
                  100 * m0, 100 * m1, moved);
    assert_true(m0 > 0.002 && m1 > 0.002);
    assert_true(moved > 20);
    free(mask[0]);
    free(mask[1]);
    free(img);
    tlbf_scene_free(sc);
    unload(&f);
}

static void test_render_shoulder(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(humerus, "holzbaur2005_upper_limb/geometry_stl_from_myo_sim/humerus.stl");
    char dir[4200];
    snprintf(dir, sizeof dir, "%s", humerus);
    *strrchr(dir, '/') = '\0';
    tlbf_scene_options so = {.geometry_dir = dir, .arc_samples = 32};
    render_model(tlbf_test_source("models/shoulder_desapio13.json"), "constrained", "shoulder", &so,
                 TLBF_VIEW_FRONT, "humerus", "shoulder_elv", 1.4);
}

static void test_render_arm26(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(model, "arm26/arm26.osim");
    tlbf_scene_options so = {.arc_samples = 32};
    /* arm26 elevates in the sagittal plane: seen from the side */
    render_model(model, NULL, "arm26", &so, TLBF_VIEW_SIDE, "r_humerus", "r_shoulder_elev", 1.4);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gltf_is_the_solvers_data),
        cmocka_unit_test(test_motion_animation),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_cli_bad_input),
    };
    const struct CMUnitTest reference[] = {
        cmocka_unit_test(test_render_shoulder),
        cmocka_unit_test(test_render_arm26),
    };
    return tlbf_test_main(argc, argv, tests, reference, NULL, NULL);
}
