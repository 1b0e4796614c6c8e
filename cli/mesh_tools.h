/* mesh_tools.h - `tlbf mesh check`, `tlbf mesh fit` and `tlbf mesh attach`
 * (cli/mesh_tools.c), dispatched by cli/cmd_mesh.c; the fitted wrap object
 * as native JSON, shared with `tlbf momentarms --fit-wraps` (docs/meshes.md). */
#ifndef TLBF_CLI_MESH_TOOLS_H
#define TLBF_CLI_MESH_TOOLS_H

#include "tlbf_mesh.h"

#include <jansson.h>

int tlbf_mesh_cmd_check(int argc, char **argv);
int tlbf_mesh_cmd_fit(int argc, char **argv);
int tlbf_mesh_cmd_attach(int argc, char **argv);

/* Take every "--geometry-path DIR" (or "--geometry-path=DIR") out of argv,
 * in order, into dirs[0..*n) (at most max); returns TLBF_EXIT_USAGE after
 * printing an error for a missing value or too many, else 0. */
int tlbf_mesh_cli_geometry_paths(int *argc, char **argv, const char **dirs, int max, int *n);

/* A fit as a native wrap object (docs/model-format.md): name, type, body,
 * sizes, translation, rotation_xyz, quadrant "all", active. */
json_t *tlbf_mesh_fit_wrap_json(const tlbf_mesh_fit *fit, const char *name, const char *body);

#endif
