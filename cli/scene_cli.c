/* scene_cli.c - the model, state or motion and bones of `tlbf scene`,
 * `render` and `view` (docs/views.md). */
#define _POSIX_C_SOURCE 200809L /* clock_gettime, strtok_r */
#include "scene_cli.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "load_model.h"

void tlbf_cli_scene_options(tlbf_cli_option *o)
{
    static const char *const names[SCENE_OPT_COUNT] = {"--variant",   "--state",      "--motion",
                                                       "--fps",       "--geometry",   "--bones",
                                                       "--no-meshes", "--arc-samples"};
    for (int k = 0; k < SCENE_OPT_COUNT; ++k)
        o[k] = (tlbf_cli_option){names[k], k != SCENE_OPT_NO_MESHES, NULL};
}

const char tlbf_cli_scene_help[] =
    "  --variant NAME     model variant of a native .json (default: the file's)\n"
    "  --state FILE       a .sto/.mot whose first row gives the coordinates (by\n"
    "                     name; degrees when the header says so); default: the\n"
    "                     model's default pose\n"
    "  --motion FILE      a .sto/.mot motion: one frame per 1/FPS s\n"
    "  --fps FPS          frames per second of the motion (0: the file's rows)\n"
    "  --geometry DIR     also look for mesh files in DIR, and for DIR/<body>.vtp\n"
    "                     (.stl, .obj, .ply) for bodies the model gives no mesh\n"
    "  --bones B=F,...    draw mesh file F in body B (e.g. ground=thorax.stl)\n"
    "  --no-meshes        draw no bones\n"
    "  --arc-samples N    points drawn inside each wrapped arc (default 400 for\n"
    "                     one pose, 48 for a motion)\n";

/* "a=x,b=y" into bodies and files (pointing into buf). */
static int split_bones(const char *spec, char *buf, size_t size, const char **body,
                       const char **file, int max)
{
    snprintf(buf, size, "%s", spec);
    int n = 0;
    for (char *save = NULL, *tok = strtok_r(buf, ",", &save); tok;
         tok = strtok_r(NULL, ",", &save)) {
        char *eq = strchr(tok, '=');
        if (!eq || eq == tok || !eq[1] || n == max) return -1;
        *eq = '\0';
        body[n] = tok, file[n] = eq + 1;
        ++n;
    }
    return n;
}

static void print_notes(tlbf_notes *notes)
{
    for (int k = 0; k < notes->count; ++k)
        tlbf_cli_note("%s", notes->lines[k]);
    tlbf_notes_free(notes);
}

static int add_frames(tlbf_cli_scene *s, const tlbf_cli_option *o, double fps,
                      const tlbf_table *values, const char *label, tlbf_notes *notes,
                      tlbf_error *err)
{
    const char *file =
        o[SCENE_OPT_MOTION].value ? o[SCENE_OPT_MOTION].value : o[SCENE_OPT_STATE].value;
    tlbf_table t = {0};
    int rc = file ? tlbf_table_read(file, &t, err) : 0;
    if (rc && !strstr(err->message, file)) tlbf_error_prefix(err, "%s: ", file);
    if (!rc && file && t.unit_note) tlbf_notes_add(notes, "%s: %s", file, t.unit_note);
    if (!rc && o[SCENE_OPT_MOTION].value) {
        rc = tlbf_scene_add_motion(s->scene, &t, file, fps, values, label, notes, err);
    } else if (!rc) {
        tlbf_state *st = NULL;
        rc = tlbf_state_create(s->sys, &st, err);
        if (!rc && file) rc = tlbf_scene_state_from_table(s->sys, &t, file, 0, st, notes, err);
        if (!rc) rc = tlbf_scene_add_state(s->scene, st, NULL, err);
        tlbf_state_free(st);
    }
    tlbf_table_free(&t);
    return rc;
}

int tlbf_cli_scene_load(const char *model, const tlbf_cli_option *o, double default_fps,
                        const tlbf_table *values, const char *label, tlbf_cli_scene *s)
{
    memset(s, 0, sizeof *s);
    if (o[SCENE_OPT_STATE].value && o[SCENE_OPT_MOTION].value)
        return tlbf_cli_error("give --state or --motion, not both"), TLBF_EXIT_USAGE;
    double fps = default_fps;
    long arc = 0;
    if (o[SCENE_OPT_FPS].value && tlbf_cli_double("--fps", o[SCENE_OPT_FPS].value, &fps))
        return TLBF_EXIT_USAGE;
    if (o[SCENE_OPT_ARC_SAMPLES].value &&
        (tlbf_cli_int("--arc-samples", o[SCENE_OPT_ARC_SAMPLES].value, &arc) || arc < 1 ||
         arc > TLBF_MUSCLE_MAX_ARC_SAMPLES))
        return tlbf_cli_error("--arc-samples: give 1 to %d", TLBF_MUSCLE_MAX_ARC_SAMPLES),
               TLBF_EXIT_USAGE;
    if (!arc) arc = o[SCENE_OPT_MOTION].value ? 48 : TLBF_SCENE_ARC_SAMPLES;
    char buf[8192];
    const char *body[64], *file[64];
    int nb = 0;
    if (o[SCENE_OPT_BONES].value &&
        (nb = split_bones(o[SCENE_OPT_BONES].value, buf, sizeof buf, body, file, 64)) < 0)
        return tlbf_cli_error("--bones: give BODY=FILE[,BODY=FILE...]"), TLBF_EXIT_USAGE;
    if (tlbf_cli_load_model(model, o[SCENE_OPT_VARIANT].value, 0, 0, &s->desc))
        return TLBF_EXIT_FAIL;
    tlbf_error err = {0};
    tlbf_notes notes = {0};
    tlbf_scene_options so = {.arc_samples = (int)arc,
                             .no_meshes = o[SCENE_OPT_NO_MESHES].value != NULL,
                             .geometry_dir = o[SCENE_OPT_GEOMETRY].value,
                             .n_bones = nb,
                             .bone_body = body,
                             .bone_file = file};
    int rc = tlbf_cli_build_system(&s->desc, 0, &s->sys, &err);
    if (!rc) rc = tlbf_scene_create(s->sys, &so, &s->scene, &notes, &err);
    if (!rc) rc = add_frames(s, o, fps, values, label, &notes, &err);
    print_notes(&notes);
    if (!rc && s->scene->n_unsolved)
        tlbf_cli_note("%d muscle path(s) could not be solved and are drawn without; the first: %s",
                      s->scene->n_unsolved, s->scene->unsolved_message);
    if (rc) {
        tlbf_cli_report(&err);
        tlbf_cli_scene_free(s);
        return TLBF_EXIT_FAIL;
    }
    return TLBF_EXIT_OK;
}

void tlbf_cli_scene_free(tlbf_cli_scene *s)
{
    tlbf_scene_free(s->scene);
    tlbf_system_free(s->sys);
    tlbf_model_desc_free(&s->desc);
    memset(s, 0, sizeof *s);
}
