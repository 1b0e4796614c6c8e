/* cmd_scene.c - `tlbf scene MODEL [--state FILE | --motion FILE] --out
 * FILE.gltf|.glb|.obj|.ply`: the model's scene exported through assimp
 * (docs/views.md). */
#define _POSIX_C_SOURCE 200809L /* clock_gettime, strtok_r */
#include <stdio.h>
#include <time.h>

#include "scene_cli.h"

static void help(void)
{
    printf("usage: tlbf scene MODEL [--state FILE | --motion FILE] --out FILE.gltf|.glb|.obj|.ply\n"
           "\n"
           "Export the model's scene as the solver computes it: bones as meshes in their\n"
           "body poses, each muscle path as a line through its computed wrap contacts\n"
           "(tangent points and arcs sampled finely), wrap surfaces as translucent\n"
           "shapes, body frames as axes and path points as markers. Written by assimp\n"
           "(glTF 2.0 text or binary, OBJ, PLY); body poses in glTF are exact doubles.\n"
           "With --motion, glTF gets an animation: the bodies move, and each frame's\n"
           "muscle lines are shown at their time (OBJ and PLY hold the first frame).\n"
           "\n"
           "options:\n"
           "%s"
           "  --out FILE         the file to write (format from the extension)\n"
           "  --help             this text\n"
           "\n"
           "Exit status: 0 written, 1 error (model, motion, meshes, output), 2 usage.\n",
           tlbf_cli_scene_help);
}

int tlbf_cmd_scene(int argc, char **argv)
{
    tlbf_cli_option o[SCENE_OPT_COUNT + 1];
    tlbf_cli_scene_options(o);
    o[SCENE_OPT_COUNT] = (tlbf_cli_option){"--out", 1, NULL};
    const char *pos[1];
    int npos = 0, code;
    if (tlbf_cli_begin(argc, argv, o, SCENE_OPT_COUNT + 1, pos, 1, 1, &npos, help,
                       "scene: expected one MODEL", &code))
        return code;
    const char *out = o[SCENE_OPT_COUNT].value;
    if (!out) return tlbf_cli_error("scene: --out FILE is required"), TLBF_EXIT_USAGE;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    tlbf_cli_scene s;
    if ((code = tlbf_cli_scene_load(pos[0], o, 60.0, NULL, NULL, &s))) return code;
    tlbf_error err = {0};
    int rc = tlbf_scene_export(s.scene, out, &err);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    if (rc) {
        tlbf_cli_scene_free(&s);
        return tlbf_cli_report(&err);
    }
    printf("scene: %s: %d bodies, %d bones, %d muscles, %d frame(s), %.3f s\n", out,
           s.scene->n_bodies, s.scene->n_bones, s.scene->n_muscles, s.scene->n_frames,
           (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec));
    tlbf_cli_scene_free(&s);
    return TLBF_EXIT_OK;
}
