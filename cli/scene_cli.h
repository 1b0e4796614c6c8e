/* scene_cli.h - what `tlbf scene`, `render` and `view` share: the model,
 * its state or motion and the bones read into a tlbf_scene, notes printed
 * (docs/views.md). */
#ifndef TLBF_SCENE_CLI_H
#define TLBF_SCENE_CLI_H

#include "cli.h"
#include "tlbf_views.h"

/* The options every scene command takes, in this order at the start of its
 * option table (tlbf_cli_scene_options fills them). */
enum {
    SCENE_OPT_VARIANT,
    SCENE_OPT_STATE,
    SCENE_OPT_MOTION,
    SCENE_OPT_FPS,
    SCENE_OPT_GEOMETRY,
    SCENE_OPT_BONES,
    SCENE_OPT_NO_MESHES,
    SCENE_OPT_ARC_SAMPLES,
    SCENE_OPT_COUNT
};
void tlbf_cli_scene_options(tlbf_cli_option *o);
/* The help lines of those options. */
extern const char tlbf_cli_scene_help[];

typedef struct tlbf_cli_scene {
    tlbf_model_desc desc;
    tlbf_system *sys;
    tlbf_scene *scene;
} tlbf_cli_scene;

/* Read MODEL, build the scene and its frames (the default pose, the --state
 * file's first row, or the --motion at --fps, default_fps when not given;
 * values, may be NULL, colour the muscles). Prints notes; on failure prints
 * the error and returns TLBF_EXIT_FAIL (or TLBF_EXIT_USAGE for bad option
 * values), with everything freed. */
int tlbf_cli_scene_load(const char *model, const tlbf_cli_option *o, double default_fps,
                        const tlbf_table *values, const char *values_label, tlbf_cli_scene *out);
void tlbf_cli_scene_free(tlbf_cli_scene *s);

#endif
