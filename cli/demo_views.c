/* demo_views.c - the pictures of `tlbf demo` (docs/views.md): Fig. 8, the
 * shoulder's muscle paths over the constrained and simple models at one
 * pose side by side, and a strip of frames of the Fig. 7 motion. */
#define _POSIX_C_SOURCE 200809L
#include "demo_views.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "load_model.h"
#include "tlbf_control.h"
#include "tlbf_views.h"

typedef struct shoulder {
    tlbf_model_desc desc;
    tlbf_system *sys;
    tlbf_scene *scene;
} shoulder;

static void shoulder_free(shoulder *s)
{
    tlbf_scene_free(s->scene);
    tlbf_system_free(s->sys);
    tlbf_model_desc_free(&s->desc);
}

static int shoulder_load(const char *model, const char *variant, const char *bones_dir, shoulder *s,
                         tlbf_error *err)
{
    memset(s, 0, sizeof *s);
    int rc = tlbf_cli_read_model(model, variant, 0, 1, &s->desc, err);
    if (!rc) rc = tlbf_system_build(&s->desc, &s->sys, err);
    tlbf_scene_options so = {.geometry_dir = bones_dir};
    if (!rc) rc = tlbf_scene_create(s->sys, &so, &s->scene, NULL, err);
    return rc;
}

/* Images side by side into one (all of height h). */
static unsigned char *side_by_side(int n, unsigned char *const *img, int w, int h)
{
    unsigned char *out = malloc((size_t)n * w * h * 4);
    if (!out) return NULL;
    for (int y = 0; y < h; ++y)
        for (int k = 0; k < n; ++k)
            memcpy(out + 4 * ((size_t)y * n * w + (size_t)k * w), img[k] + 4 * (size_t)y * w,
                   4 * (size_t)w);
    return out;
}

/* Render frames[0..n) of scenes[k] (one per image) with one camera box. */
static int render_row(int n, tlbf_scene *const *scenes, const int *frames, int w, int h,
                      tlbf_view_dir view, const char *path, tlbf_error *err)
{
    double box[6] = {INFINITY, INFINITY, INFINITY, -INFINITY, -INFINITY, -INFINITY};
    for (int k = 0; k < n; ++k) {
        double lo[3], hi[3];
        tlbf_scene_bounds(scenes[k], frames[k], lo, hi);
        for (int i = 0; i < 3; ++i)
            box[i] = fmin(box[i], lo[i]), box[3 + i] = fmax(box[3 + i], hi[i]);
    }
    unsigned char *img[16] = {0};
    int rc = n > 16 ? tlbf_error_set(err, TLBF_EINVAL, "at most 16 pictures in a row") : 0;
    for (int k = 0; !rc && k < n; ++k) {
        img[k] = malloc((size_t)w * h * 4);
        tlbf_render_options ro = {
            .width = w, .height = h, .view = view, .frame = frames[k], .fit_box = box};
        rc = img[k] ? tlbf_scene_render(scenes[k], &ro, img[k], err)
                    : tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    }
    unsigned char *row = rc ? NULL : side_by_side(n, img, w, h);
    if (!rc) rc = row ? tlbf_png_write(path, n * w, h, row, err) : TLBF_ENOMEM;
    free(row);
    for (int k = 0; k < n; ++k)
        free(img[k]);
    return rc;
}

/* Fig. 8: both variants at shoulder_elv 1.2 rad in the plane elv_angle 0.5. */
static int fig8(const char *model, const char *bones, const char *out, tlbf_error *err)
{
    static const char *const variants[2] = {"constrained", "simple"};
    shoulder s[2];
    int rc = 0, n = 0;
    for (; !rc && n < 2; ++n) {
        rc = shoulder_load(model, variants[n], bones, &s[n], err);
        tlbf_state *st = NULL;
        if (!rc) rc = tlbf_state_create(s[n].sys, &st, err);
        double q[64];
        if (!rc && tlbf_system_n(s[n].sys) > 64)
            rc = tlbf_error_set(err, TLBF_EINVAL, "too many coordinates");
        if (!rc) {
            tlbf_state_get_q(s[n].sys, st, q);
            q[tlbf_system_find_coordinate(s[n].sys, "elv_angle")] = 0.5;
            q[tlbf_system_find_coordinate(s[n].sys, "shoulder_elv")] = 1.2;
            rc = tlbf_state_set_q(s[n].sys, st, q, err);
        }
        if (!rc) rc = tlbf_state_assemble(s[n].sys, st, err);
        if (!rc) rc = tlbf_scene_add_state(s[n].scene, st, NULL, err);
        tlbf_state_free(st);
    }
    char path[4400];
    snprintf(path, sizeof path, "%s/fig8.png", out);
    tlbf_scene *scenes[2] = {s[0].scene, s[1].scene};
    const int frames[2] = {0, 0};
    if (!rc) rc = render_row(2, scenes, frames, 800, 900, TLBF_VIEW_FRONT, path, err);
    if (!rc) printf("figure: %s (constrained left, simple right)\n", path);
    for (int k = 0; k < n; ++k)
        shoulder_free(&s[k]);
    return rc;
}

/* The Fig. 7 motion (constrained) as six frames, 0.3 s apart. */
static int fig7_strip(const char *source, const char *model, const char *bones, const char *out,
                      const char *out_root, tlbf_error *err)
{
    char motion[4200];
    snprintf(motion, sizeof motion, "%s/fig7/constrained_q.sto", out_root);
    struct stat sb;
    if (stat(motion, &sb)) { /* the fig7 step has not run: run its scenario here */
        char path[4400], dir[4400];
        snprintf(path, sizeof path, "%s/models/scenarios/fig7.json", source);
        snprintf(dir, sizeof dir, "%s/fig7", out_root);
        mkdir(dir, 0755);
        tlbf_scenario sc;
        tlbf_scenario_result res;
        memset(&res, 0, sizeof res);
        int rc = tlbf_scenario_read(path, &sc, err);
        if (rc) return rc;
        tlbf_scenario_options so = {dir, 1, 0.0};
        rc = tlbf_scenario_run(&sc, &so, &res, err);
        tlbf_scenario_result_free(&res);
        tlbf_scenario_free(&sc);
        if (rc) return rc;
    }
    shoulder s;
    tlbf_table t = {0};
    int rc = shoulder_load(model, "constrained", bones, &s, err);
    if (!rc) rc = tlbf_table_read(motion, &t, err);
    if (!rc) rc = tlbf_scene_add_motion(s.scene, &t, motion, 1.0 / 0.3, NULL, NULL, NULL, err);
    char path[4400];
    snprintf(path, sizeof path, "%s/fig7_strip.png", out);
    tlbf_scene *scenes[16];
    int frames[16], n = s.scene ? s.scene->n_frames : 0;
    if (n > 16) n = 16;
    for (int k = 0; k < n; ++k)
        scenes[k] = s.scene, frames[k] = k;
    if (!rc) rc = render_row(n, scenes, frames, 400, 450, TLBF_VIEW_FRONT, path, err);
    if (!rc) printf("figure: %s (%d frames of the Fig. 7 motion, 0.3 s apart)\n", path, n);
    tlbf_table_free(&t);
    shoulder_free(&s);
    return rc;
}

int tlbf_demo_views(const char *source_dir, const char *data_dir, const char *out_dir,
                    json_t *entry)
{
    json_object_set_new(entry, "step", json_string("fig8"));
    char model[4200], bones[4200], out[4200]; /* callers' paths are < 4096 */
    snprintf(model, sizeof model, "%s/models/shoulder_desapio13.json", source_dir);
    struct stat sb;
    if (!out_dir || stat(model, &sb)) { /* as step fig7: a private source tree, or no --out */
        if (out_dir)
            printf("%s not in this source tree: step not run\n", model);
        else
            printf("no --out: no pictures written, step not run\n");
        return 2;
    }
    snprintf(bones, sizeof bones, "%s/holzbaur2005_upper_limb/geometry_stl_from_myo_sim", data_dir);
    snprintf(out, sizeof out, "%s/fig8", out_dir);
    mkdir(out, 0755);
    const int have_bones = stat(bones, &sb) == 0;
    if (!have_bones) printf("no %s: the pictures show no bones\n", bones);
    tlbf_error err = {0};
    int rc = fig8(model, have_bones ? bones : NULL, out, &err);
    if (!rc) rc = fig7_strip(source_dir, model, have_bones ? bones : NULL, out, out_dir, &err);
    if (rc) tlbf_cli_report(&err);
    json_object_set_new(entry, "status", json_string(rc ? "failed" : "passed"));
    if (rc) json_object_set_new(entry, "message", json_string(err.message));
    fflush(stdout);
    return rc ? -1 : 0;
}
