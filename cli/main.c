/* main.c - the tlbf program: dispatches to the subcommands in cli/cmd_*.c. */
#include "cli.h"

#include <stdio.h>
#include <string.h>

/* Each subcommand's entry point. Declared weak so that a subcommand whose
 * file is not part of this build is reported as missing instead of failing
 * the link; every command listed here ships in a full build. */
#define TLBF_COMMAND(name) int tlbf_cmd_##name(int argc, char **argv) __attribute__((weak));
TLBF_COMMAND(demo)
TLBF_COMMAND(info)
TLBF_COMMAND(check)
TLBF_COMMAND(simulate)
TLBF_COMMAND(convert)
TLBF_COMMAND(invdyn)
TLBF_COMMAND(forward)
TLBF_COMMAND(qpsolve)
TLBF_COMMAND(qpbench)
TLBF_COMMAND(momentarms)
TLBF_COMMAND(mesh)
TLBF_COMMAND(posture)
TLBF_COMMAND(study)
TLBF_COMMAND(reach)
TLBF_COMMAND(effort)
TLBF_COMMAND(so)
TLBF_COMMAND(scene)
TLBF_COMMAND(render)
TLBF_COMMAND(view)
#undef TLBF_COMMAND

typedef struct command {
    const char *name;
    int (*run)(int, char **);
    const char *summary;
} command;

static void usage(FILE *out, const command *cmds, size_t n)
{
    fprintf(out,
            "usage: tlbf COMMAND [OPTIONS]   (tlbf COMMAND --help for each)\n\n"
            "tlbf - task-level biomechanical framework (De Sapio, Khatib & Delp 2012)\n\n"
            "commands:\n");
    for (size_t i = 0; i < n; ++i)
        if (cmds[i].run) fprintf(out, "  %-10s %s\n", cmds[i].name, cmds[i].summary);
}

int main(int argc, char **argv)
{
    const command cmds[] = {
        {"demo", tlbf_cmd_demo, "the main job: shipped models, self-checks, figures"},
        {"info", tlbf_cmd_info, "summarize a model (.osim or native .json)"},
        {"check", tlbf_cmd_check, "dynamics self-check of a model against Simbody"},
        {"simulate", tlbf_cmd_simulate, "forward simulation of a model or a control scenario"},
        {"convert", tlbf_cmd_convert, "convert an OpenSim .osim model to the native format"},
        {"invdyn", tlbf_cmd_invdyn, "inverse dynamics over a motion (.mot/.sto)"},
        {"forward", tlbf_cmd_forward, "forward simulation driven by muscle excitations"},
        {"qpsolve", tlbf_cmd_qpsolve, "solve a QP given in JSON"},
        {"qpbench", tlbf_cmd_qpbench, "accuracy and speed benchmark of the QP solvers"},
        {"momentarms", tlbf_cmd_momentarms, "muscle lengths, moment arms and capacities over a sweep"},
        {"mesh", tlbf_cmd_mesh, "measure a bone mesh (.vtp, STL, OBJ, PLY, ...)"},
        {"posture", tlbf_cmd_posture, "predict the least-effort posture over targets and loads"},
        {"study", tlbf_cmd_study, "Monte Carlo study of muscle parameters (static optimization)"},
        {"reach", tlbf_cmd_reach, "least-action movement to a hand target (Fig. 13, reconstructed)"},
        {"effort", tlbf_cmd_effort, "muscle effort and capacity at a state (eqs. 47-49)"},
        {"so", tlbf_cmd_so, "static optimization over a motion, as OpenSim's"},
        {"scene", tlbf_cmd_scene, "export bones, muscle paths and wraps (glTF, GLB, OBJ, PLY)"},
        {"render", tlbf_cmd_render, "picture of a model at a state, offscreen (PNG)"},
        {"view", tlbf_cmd_view, "interactive page of a model and motion for the browser"},
    };
    const size_t n = sizeof cmds / sizeof cmds[0];
    if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "-h") ||
        !strcmp(argv[1], "help")) {
        usage(stdout, cmds, n);
        return argc < 2 ? TLBF_EXIT_USAGE : TLBF_EXIT_OK;
    }
    for (size_t i = 0; i < n; ++i) {
        if (!strcmp(argv[1], cmds[i].name)) {
            if (!cmds[i].run)
                return tlbf_cli_error("command '%s' is not part of this build", argv[1]);
            return cmds[i].run(argc - 1, argv + 1);
        }
    }
    tlbf_cli_error("unknown command '%s'", argv[1]);
    usage(stderr, cmds, n);
    return TLBF_EXIT_USAGE;
}
