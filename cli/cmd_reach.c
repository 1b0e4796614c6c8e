/* cmd_reach.c - `tlbf reach SCENARIO.json --out DIR`: the trajectory-based
 * effort model, reconstruction R3 (docs/prediction.md, "The trajectory
 * model"): the movement from the scenario's initial posture to its first
 * target that minimizes the discretized action of criterion (91). */
#define _POSIX_C_SOURCE 200809L
#include "cli.h"
#include "tlbf_analysis.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

static void help(void)
{
    printf("usage: tlbf reach SCENARIO.json --out DIR [--no-plot]\n\n"
           "Reconstruction R3 of the chapter's trajectory model (its eqs. (72)-(89) are\n"
           "missing; docs/prediction.md says what is reconstructed and why): the knots of a\n"
           "movement from the scenario's \"initial\" posture to its first target that\n"
           "minimize the discretized action I = h sum U_k of criterion (91), the hand on\n"
           "the target at the end. Writes to DIR: reach.sto (q(t)), reach.csv (t, hand\n"
           "position, U), reach_summary.json (the action, iterations, first and last\n"
           "postures) and NAME.svg/.png (initial and final configurations, U(t)).\n\n"
           "  --out DIR    output folder (created)\n"
           "  --no-plot    leave the figure out\n");
}

int tlbf_cmd_reach(int argc, char **argv)
{
    tlbf_cli_option o[] = {{"--out", 1, NULL}, {"--no-plot", 0, NULL}};
    const char *pos[1];
    int npos = 0, code;
    if (tlbf_cli_begin(argc, argv, o, 2, pos, 1, 1, &npos, help,
                       "reach: expected one scenario file (tlbf reach SCENARIO.json --out DIR)",
                       &code))
        return code;
    if (!o[0].value) {
        tlbf_cli_error("reach: --out DIR is required");
        return TLBF_EXIT_USAGE;
    }
    tlbf_posture_scenario sc;
    tlbf_notes notes = {0};
    tlbf_error err = {0};
    int rc = tlbf_posture_scenario_read(pos[0], &sc, &notes, &err);
    for (int i = 0; i < notes.count; ++i)
        tlbf_cli_note("%s", notes.lines[i]);
    tlbf_notes_free(&notes);
    if (rc) return tlbf_cli_report(&err);
    if (!sc.has_reach) {
        tlbf_posture_scenario_free(&sc);
        return tlbf_cli_error("%s: no \"reach\" object: not a trajectory scenario (tlbf posture "
                              "runs posture scenarios)",
                              pos[0]);
    }
    if (tlbf_cli_make_dirs(o[0].value)) {
        tlbf_posture_scenario_free(&sc);
        return tlbf_cli_error("%s: cannot create the output folder: %s", o[0].value,
                              strerror(errno));
    }
    tlbf_posture *ws = NULL;
    tlbf_reach_result res = {0};
    rc = tlbf_posture_create(sc.sys, &sc.opt, &ws, &err);
    if (!rc) rc = tlbf_reach_solve(ws, &sc.reach, sc.q0, sc.targets, &res, &err);
    if (!rc) rc = tlbf_reach_write(&sc, &res, o[0].value, o[1].value == NULL, &err);
    if (rc) {
        code = tlbf_cli_report(&err);
    } else {
        printf("reach: %d knots over %g s: action I = %.10g, hand %.2e m from the target; %d "
               "BFGS iterations in %d rounds; files in %s\n",
               res.knots, sc.reach.duration, res.action, res.target_error, res.iterations,
               res.rounds, o[0].value);
        code = TLBF_EXIT_OK;
    }
    tlbf_reach_result_free(&res);
    tlbf_posture_free(ws);
    tlbf_posture_scenario_free(&sc);
    return code;
}
