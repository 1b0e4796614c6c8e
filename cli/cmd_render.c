/* cmd_render.c - `tlbf render MODEL [--state FILE] [--view front|side|top|iso]
 * [--size WxH] --out FILE.png`: a picture of the scene, drawn offscreen by
 * Mesa (docs/views.md). */
#define _POSIX_C_SOURCE 200809L /* clock_gettime, strtok_r */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "scene_cli.h"

static void help(void)
{
    printf("usage: tlbf render MODEL [--state FILE] [--view front|side|top|iso] [--size WxH]\n"
           "                   --out FILE.png\n"
           "\n"
           "Draw the model's scene (bones, muscle paths through their computed wrap\n"
           "contacts, translucent wrap surfaces, path points, body frames) offscreen\n"
           "with Mesa's software renderer (no display or GPU needed) and write a PNG.\n"
           "With --motion, --frame K picks the frame.\n"
           "\n"
           "options:\n"
           "%s"
           "  --view V           front (from +x), side (from +z), top (from +y) or iso\n"
           "  --size WxH         image size in pixels (default 1280x960)\n"
           "  --frame K          frame of the motion to draw (default 0)\n"
           "  --mask BODY        draw only BODY's bones, white on black (a mask)\n"
           "  --out FILE.png     the picture\n"
           "  --help             this text\n"
           "\n"
           "Exit status: 0 written, 1 error (model, meshes, output), 2 usage.\n",
           tlbf_cli_scene_help);
}

enum { O_VIEW = SCENE_OPT_COUNT, O_SIZE, O_FRAME, O_MASK, O_OUT, O_COUNT };

int tlbf_cmd_render(int argc, char **argv)
{
    tlbf_cli_option o[O_COUNT];
    tlbf_cli_scene_options(o);
    o[O_VIEW] = (tlbf_cli_option){"--view", 1, NULL};
    o[O_SIZE] = (tlbf_cli_option){"--size", 1, NULL};
    o[O_FRAME] = (tlbf_cli_option){"--frame", 1, NULL};
    o[O_MASK] = (tlbf_cli_option){"--mask", 1, NULL};
    o[O_OUT] = (tlbf_cli_option){"--out", 1, NULL};
    const char *pos[1];
    int npos = 0, code;
    if (tlbf_cli_begin(argc, argv, o, O_COUNT, pos, 1, 1, &npos, help, "render: expected one MODEL",
                       &code))
        return code;
    if (!o[O_OUT].value)
        return tlbf_cli_error("render: --out FILE.png is required"), TLBF_EXIT_USAGE;
    tlbf_render_options ro = {.width = 1280, .height = 960, .mask_body = o[O_MASK].value};
    if (o[O_VIEW].value && (int)(ro.view = tlbf_view_dir_from_name(o[O_VIEW].value)) < 0)
        return tlbf_cli_error("--view: '%s' is not front, side, top or iso", o[O_VIEW].value),
               TLBF_EXIT_USAGE;
    char tail;
    if (o[O_SIZE].value &&
        (sscanf(o[O_SIZE].value, "%dx%d%c", &ro.width, &ro.height, &tail) != 2 || ro.width < 16 ||
         ro.height < 16 || ro.width > 16384 || ro.height > 16384))
        return tlbf_cli_error("--size: '%s' is not WxH (16 to 16384 each)", o[O_SIZE].value),
               TLBF_EXIT_USAGE;
    long frame = 0;
    if (o[O_FRAME].value && tlbf_cli_int("--frame", o[O_FRAME].value, &frame))
        return TLBF_EXIT_USAGE;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    tlbf_cli_scene s;
    if ((code = tlbf_cli_scene_load(pos[0], o, 0.0, NULL, NULL, &s))) return code;
    if (frame < 0 || frame >= s.scene->n_frames) {
        tlbf_cli_scene_free(&s);
        return tlbf_cli_error("--frame: %ld is not a frame (0 to %d)", frame,
                              s.scene->n_frames - 1),
               TLBF_EXIT_USAGE;
    }
    ro.frame = (int)frame;
    unsigned char *rgba = malloc((size_t)ro.width * (size_t)ro.height * 4);
    tlbf_error err = {0};
    int rc = rgba ? tlbf_scene_render(s.scene, &ro, rgba, &err)
                  : tlbf_error_set(&err, TLBF_ENOMEM, "out of memory for the image");
    if (!rc) rc = tlbf_png_write(o[O_OUT].value, ro.width, ro.height, rgba, &err);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    free(rgba);
    if (!rc)
        printf("render: %s: %dx%d, %d bones, %d muscles, %.3f s\n", o[O_OUT].value, ro.width,
               ro.height, s.scene->n_bones, s.scene->n_muscles,
               (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec));
    tlbf_cli_scene_free(&s);
    return rc ? tlbf_cli_report(&err) : TLBF_EXIT_OK;
}
