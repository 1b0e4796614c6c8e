/* cmd_reach.c - `tlbf reach SCENARIO.json --out DIR`: the trajectory-based
 * effort model (docs/prediction.md, "The trajectory model"): reconstruction
 * R3, the movement from the scenario's initial posture to its first target
 * that minimizes the discretized action of criterion (91), and/or R1, the
 * hand driven there by task-level control while the posture descends a
 * static effort in the null space ("reach.method"). */
#define _POSIX_C_SOURCE 200809L
#include "cli.h"
#include "tlbf_analysis.h"
#include "tlbf_control.h"

#include <errno.h>
#include <math.h>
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
           "postures) and NAME.svg/.png (initial and final configurations, U(t)).\n"
           "With \"reach\": {\"method\": \"R1\" or \"both\", \"R1\": {...}}, reconstruction R1\n"
           "runs too (first): task-level control of the hand to the target with the\n"
           "posture descending a static effort in the null space, written to\n"
           "reach_r1.sto, reach_r1.csv and reach_r1_summary.json; with \"both\" the summary\n"
           "compares R1's action on R3's knots with R3's, and the figure shows both.\n\n"
           "  --out DIR    output folder (created)\n"
           "  --no-plot    leave the figure out\n");
}

/* R1 from the scenario's initial posture to its first target; what it
 * computed is written even when the run stopped early (then its code). */
static int run_r1(const tlbf_posture_scenario *sc, tlbf_posture *ws, const char *dir, int plot,
                  tlbf_reach_r1_result *r1, tlbf_error *err)
{
    tlbf_reach_r1 *law = NULL;
    int rc = tlbf_reach_r1_create(ws, sc->opt.hand_body, sc->opt.hand_station, &sc->reach_r1,
                                  sc->targets, &law, err);
    if (!rc) rc = tlbf_reach_r1_run(law, sc->q0, r1, err);
    tlbf_reach_r1_free(law);
    if (r1->samples > 0) {
        tlbf_error e = {0};
        int wrc = tlbf_reach_r1_write(sc, r1, NULL, NAN, dir, plot, &e);
        if (!rc && wrc) {
            *err = e;
            rc = wrc;
        }
    }
    return rc;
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
    tlbf_reach_r1_result r1 = {0};
    int plot = o[1].value == NULL, want_r1 = sc.reach_method != TLBF_REACH_METHOD_R3;
    int want_r3 = sc.reach_method != TLBF_REACH_METHOD_R1;
    rc = tlbf_posture_create(sc.sys, &sc.opt, &ws, &err);
    /* R1 on a workspace of its own: the path engine's warm starts then do not
     * depend on whether R1 ran, so R3's result is the same either way */
    if (!rc && want_r1) {
        tlbf_posture *ws1 = NULL;
        rc = tlbf_posture_create(sc.sys, &sc.opt, &ws1, &err);
        if (!rc) rc = run_r1(&sc, ws1, o[0].value, plot && !want_r3, &r1, &err);
        tlbf_posture_free(ws1);
    }
    if (!rc && want_r3) rc = tlbf_reach_solve(ws, &sc.reach, sc.q0, sc.targets, &res, &err);
    if (!rc && want_r3) rc = tlbf_reach_write(&sc, &res, o[0].value, plot && !want_r1, &err);
    double compared = NAN;
    if (!rc && want_r1 && want_r3) {
        tlbf_error e = {0};
        if (tlbf_reach_r1_action_on_knots(ws, &sc.reach, &r1, sc.targets, &compared, NULL, &e))
            tlbf_cli_note("%s: %s", pos[0], e.message);
        rc = tlbf_reach_r1_write(&sc, &r1, &res, compared, o[0].value, plot, &err);
    }
    if (rc) {
        if (!strstr(err.message, pos[0])) tlbf_error_prefix(&err, "%s: ", pos[0]);
        code = tlbf_cli_report(&err);
    } else {
        if (want_r1)
            printf("reach R1: %g s, %ld steps: action I = %.10g, hand %.2e m from the target, "
                   "U_s %.6g -> %.6g, null-space gradient %.2e; %.2f s CPU\n",
                   sc.reach_r1.duration, r1.steps, r1.action, r1.target_error,
                   r1.samples > 0 ? r1.Us[0] : NAN, r1.samples > 0 ? r1.Us[r1.samples - 1] : NAN,
                   r1.null_gradient, r1.cpu_seconds);
        if (want_r3)
            printf("reach: %d knots over %g s: action I = %.10g, hand %.2e m from the target; %d "
                   "BFGS iterations in %d rounds; files in %s\n",
                   res.knots, sc.reach.duration, res.action, res.target_error, res.iterations,
                   res.rounds, o[0].value);
        if (want_r1 && want_r3)
            printf("reach: on R3's %d knots R1's action is %.10g, R3's %.10g\n", res.knots,
                   compared, res.action);
        if (want_r1 && r1.first_out_of_range >= 0)
            tlbf_cli_note("%s: reach R1 left the range of '%s' at t = %g s (R1 does not hold "
                          "the coordinates' ranges)",
                          pos[0], tlbf_system_coordinate_name(sc.sys, r1.out_of_range_coordinate),
                          r1.t[r1.first_out_of_range]);
        if (!want_r3) printf("reach R1: files in %s\n", o[0].value);
        code = TLBF_EXIT_OK;
    }
    tlbf_reach_r1_result_free(&r1);
    tlbf_reach_result_free(&res);
    tlbf_posture_free(ws);
    tlbf_posture_scenario_free(&sc);
    return code;
}
