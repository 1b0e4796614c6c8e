/* cmd_posture.c - `tlbf posture SCENARIO.json --out DIR`: posture prediction
 * on the self-motion manifold over the scenario's targets and hand loads, as
 * one sweep on threads and, under mpirun, over MPI ranks (docs/prediction.md,
 * docs/scaling.md). */
#define _POSIX_C_SOURCE 200809L
#include "cli.h"
#include "posture_run.h"
#include "sweep_cli.h"
#include "tlbf_analysis.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static void help(void)
{
    printf("usage: tlbf posture SCENARIO.json --out DIR [--threads N] [--restart] [--no-plot]\n"
           "       mpirun -n N tlbf posture SCENARIO.json --out DIR\n\n"
           "Predicts the posture that minimizes muscle effort U = ||a||^2 (the activation QP\n"
           "at each posture) among all postures that put the hand on a target, for each\n"
           "target and hand load of the scenario (docs/prediction.md). Writes to DIR:\n"
           "  effort.csv      target, load_kg, parameter, U, status: one row per QP\n"
           "  summary.json    the manifold minimum per target and load, with its posture\n"
           "  NAME.svg/.png   U along the sampled family, one curve per load, minima marked\n"
           "  sweep.journal   the finished units: a run stopped half-way resumes from it\n\n"
           "  --out DIR      output folder (created)\n"
           "  --threads N    threads of this process (default: every core; 1 per rank under\n"
           "                 mpirun unless given)\n"
           "  --restart      ignore and replace an existing journal instead of resuming\n"
           "  --no-plot      leave the figure out\n"
           "  --quiet        no progress lines\n\n"
           "Progress (done/total, rate, time left) goes to stderr.\n");
}

static void print_minima(const tlbf_posture_scenario *sc, const tlbf_sweep_result *res)
{
    int K = sc->samples;
    for (long u = 0; u < res->n_units; ++u) {
        const tlbf_sweep_unit *un = &res->units[u];
        int t = (int)(u / sc->n_loads), l = (int)(u % sc->n_loads);
        if (un->code) {
            tlbf_cli_error("%s", un->message ? un->message : "unit failed");
            continue;
        }
        const double *m = un->values + 3 * K;
        printf("target %d, load %g kg: minimum U = %.6g at %s = %.6f (sampled: %.6g at %.6f; "
               "%g QPs in the search)\n",
               t, sc->loads[l], m[2], sc->param_label, m[1], m[4], m[3], m[5]);
    }
}

/* 1 when the first target's minimizing parameter moves one way over the loads. */
static int minima_monotonic(const tlbf_posture_scenario *sc, const tlbf_sweep_result *res)
{
    int sign = 0;
    for (int l = 1; l < sc->n_loads && l < res->n_units; ++l) {
        const tlbf_sweep_unit *a = &res->units[l - 1], *b = &res->units[l];
        if (a->code || b->code) return 0;
        double pa = a->values[3 * sc->samples + 1], pb = b->values[3 * sc->samples + 1];
        int s = pb > pa ? 1 : pb < pa ? -1 : 0;
        if (s == 0 || (sign && s != sign)) return 0;
        sign = s;
    }
    return 1;
}

static int run(const tlbf_posture_scenario *sc, const tlbf_cli_sweep *c, int plot, int root,
               int *monotonic)
{
    tlbf_error err = {0};
    char signature[512];
    if (tlbf_posture_signature(sc, signature, sizeof signature, &err)) return tlbf_cli_report(&err);
    tlbf_sweep_ops ops;
    tlbf_posture_sweep_ops(sc, &ops);
    tlbf_sweep_result res;
    if (tlbf_cli_sweep_run(c, signature, tlbf_posture_units(sc), &ops, root, &res))
        return TLBF_EXIT_FAIL;
    int rc;
    int code = TLBF_EXIT_OK;
    if (res.is_root) {
        rc = tlbf_posture_write(sc, &res, c->out, plot, &err);
        if (rc) code = tlbf_cli_report(&err);
        print_minima(sc, &res);
        if (monotonic) *monotonic = minima_monotonic(sc, &res);
        tlbf_cli_sweep_summary(c, &res);
        if (res.failed) code = TLBF_EXIT_FAIL;
    }
    tlbf_sweep_result_free(&res);
    return code;
}

int tlbf_cli_posture_run(const char *scenario, const char *out_dir, long threads, int restart,
                         int plot, int quiet, int *monotonic)
{
    if (monotonic) *monotonic = 0;
    if (tlbf_cli_sweep_check_mpi("posture")) return TLBF_EXIT_FAIL;
    int root = tlbf_cli_launcher_rank() == 0;
    tlbf_posture_scenario sc;
    tlbf_notes notes = {0};
    tlbf_error err = {0};
    int rc = tlbf_posture_scenario_read(scenario, &sc, &notes, &err);
    for (int i = 0; root && i < notes.count; ++i)
        tlbf_cli_note("%s", notes.lines[i]);
    tlbf_notes_free(&notes);
    if (rc) return root ? tlbf_cli_report(&err) : TLBF_EXIT_FAIL;
    if (tlbf_cli_make_dirs(out_dir)) {
        tlbf_posture_scenario_free(&sc);
        return tlbf_cli_error("%s: cannot create the output folder: %s", out_dir, strerror(errno));
    }
    const tlbf_cli_sweep c = {"posture", "units", out_dir, threads, restart, quiet};
    int code = run(&sc, &c, plot, root, monotonic);
    tlbf_posture_scenario_free(&sc);
    return code;
}

int tlbf_cmd_posture(int argc, char **argv)
{
    tlbf_cli_option o[] = {{"--out", 1, NULL},
                           {"--threads", 1, NULL},
                           {"--restart", 0, NULL},
                           {"--no-plot", 0, NULL},
                           {"--quiet", 0, NULL}};
    const char *pos[1];
    int npos = 0, code;
    if (tlbf_cli_begin(argc, argv, o, 5, pos, 1, 1, &npos, help,
                       "posture: expected one scenario file (tlbf posture SCENARIO.json --out DIR)",
                       &code))
        return code;
    if (!o[0].value) {
        tlbf_cli_error("posture: --out DIR is required");
        return TLBF_EXIT_USAGE;
    }
    long threads = 0;
    if (o[1].value && tlbf_cli_threads(o[1].value, &threads)) return TLBF_EXIT_USAGE;
    return tlbf_cli_posture_run(pos[0], o[0].value, threads, o[2].value != NULL, o[3].value == NULL,
                                o[4].value != NULL, NULL);
}
