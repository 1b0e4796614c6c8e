/* cmd_posture.c - `tlbf posture SCENARIO.json --out DIR`: posture prediction
 * on the self-motion manifold over the scenario's targets and hand loads, as
 * one sweep on threads and, under mpirun, over MPI ranks (docs/prediction.md,
 * docs/scaling.md). */
#define _POSIX_C_SOURCE 200809L
#include "cli.h"
#include "posture_run.h"
#include "tlbf_analysis.h"

#include <errno.h>
#include <signal.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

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

/* This process's MPI rank from the launcher's environment (0 without one),
 * known before MPI starts: only rank 0 prints. */
static int launcher_rank(void)
{
    const char *v = getenv("OMPI_COMM_WORLD_RANK");
    if (!v) v = getenv("PMIX_RANK");
    if (!v) v = getenv("PMI_RANK");
    return v ? atoi(v) : 0;
}

/* A sweep stopped by a signal (Ctrl-C, or mpirun ending the job because a
 * rank died) says where its finished units are: prepared before, written
 * with write(2), the one call a signal handler may make here. */
static char stop_message[4400];
static size_t stop_length;

static void on_stop(int sig)
{
    if (write(STDERR_FILENO, stop_message, stop_length) < 0) stop_length = 0;
    signal(sig, SIG_DFL);
    raise(sig);
}

static void catch_stops(const char *journal)
{
    snprintf(stop_message, sizeof stop_message,
             "tlbf: error: posture: the sweep was stopped before the end; the units it finished "
             "are kept in %s: run the same command again to resume from them\n",
             journal);
    stop_length = strlen(stop_message);
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_stop;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);
}

static void progress(void *user, const tlbf_sweep_progress *p)
{
    (void)user;
    char buf[256];
    tlbf_sweep_progress_format(p, buf, sizeof buf);
    fprintf(stderr, "tlbf: posture: %s\n", buf);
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

static int run(const tlbf_posture_scenario *sc, const char *out, long threads, int restart,
               int plot, int quiet, int root, int *monotonic)
{
    tlbf_error err = {0};
    char journal[4096], signature[512];
    snprintf(journal, sizeof journal, "%s/sweep.journal", out);
    if (tlbf_posture_signature(sc, signature, sizeof signature, &err)) return tlbf_cli_report(&err);
    if (root && restart && unlink(journal) && errno != ENOENT)
        return tlbf_cli_error("%s: cannot remove: %s", journal, strerror(errno));
    if (root) catch_stops(journal);
    tlbf_sweep_ops ops;
    tlbf_posture_sweep_ops(sc, &ops);
    tlbf_sweep_options so = {.threads = (int)threads,
                             .journal = journal,
                             .signature = signature,
                             .use_mpi = 1,
                             .progress = quiet ? NULL : progress};
    if (threads <= 0 && tlbf_sweep_mpi_launched()) so.threads = 1;
    tlbf_sweep_result res;
    int rc = tlbf_sweep_run(tlbf_posture_units(sc), &ops, &so, &res, &err);
    if (rc) {
        if (res.is_root || !res.ranks) tlbf_cli_report(&err);
        if (root) tlbf_cli_note("the finished units are kept in %s: run again to resume", journal);
        tlbf_sweep_result_free(&res);
        return TLBF_EXIT_FAIL;
    }
    int code = TLBF_EXIT_OK;
    if (res.is_root) {
        rc = tlbf_posture_write(sc, &res, out, plot, &err);
        if (rc) code = tlbf_cli_report(&err);
        print_minima(sc, &res);
        if (monotonic) *monotonic = minima_monotonic(sc, &res);
        printf("summary: %ld units (%ld resumed from the journal, %ld computed, %ld failed) on %d "
               "rank%s x %d thread%s in %.3g s; files in %s\n",
               res.n_units, res.resumed, res.n_units - res.resumed, res.failed, res.ranks,
               res.ranks == 1 ? "" : "s", res.threads, res.threads == 1 ? "" : "s",
               res.wall_seconds, out);
        if (res.failed) code = TLBF_EXIT_FAIL;
    }
    tlbf_sweep_result_free(&res);
    return code;
}

int tlbf_cli_posture_run(const char *scenario, const char *out_dir, long threads, int restart,
                         int plot, int quiet, int *monotonic)
{
    if (monotonic) *monotonic = 0;
    if (tlbf_sweep_mpi_launched() && !tlbf_sweep_mpi_built())
        return tlbf_cli_error("posture: launched by mpirun, but this tlbf was built without MPI "
                              "(install libopenmpi-dev and rebuild): every rank would run the "
                              "whole sweep");
    int root = launcher_rank() == 0;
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
    int code = run(&sc, out_dir, threads, restart, plot, quiet, root, monotonic);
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
    if (o[1].value &&
        (tlbf_cli_int("--threads", o[1].value, &threads) || threads < 1 || threads > 4096)) {
        if (threads < 1 || threads > 4096) tlbf_cli_error("--threads: expected 1 to 4096");
        return TLBF_EXIT_USAGE;
    }
    return tlbf_cli_posture_run(pos[0], o[0].value, threads, o[2].value != NULL, o[3].value == NULL,
                                o[4].value != NULL, NULL);
}
