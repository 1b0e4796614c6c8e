/* cmd_study.c - `tlbf study STUDY.json --out DIR`: a Monte Carlo study of
 * muscle parameters, one static optimization or moment-arm sweep per
 * sampled model, as one sweep on threads and, under mpirun, over MPI ranks
 * (docs/scaling.md, "Parameter studies"). */
#define _POSIX_C_SOURCE 200809L
#include "cli.h"
#include "tlbf_analysis.h"

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static void help(void)
{
    printf("usage: tlbf study STUDY.json --out DIR [--threads N] [--restart] [--quiet]\n"
           "       tlbf study STUDY.json --out DIR --write-model UNIT\n"
           "       mpirun -n N tlbf study STUDY.json --out DIR\n\n"
           "A Monte Carlo study of muscle parameters: the study names a base model, a motion,\n"
           "static optimization's options, N samples, a seed and the distributions of scale\n"
           "factors of max_isometric_force, optimal_fiber_length and tendon_slack_length.\n"
           "Each sample is one model, drawn from (seed, sample) alone, on which static\n"
           "optimization runs over the motion. A study with \"momentarms\" instead sweeps a\n"
           "coordinate of each model (path_point_offset displaces its path points, metres)\n"
           "and gives per muscle the peak |moment arm|, the one at mid-range and the length\n"
           "range (docs/scaling.md). Writes to DIR:\n"
           "  study.csv       one row per sample, in sample order: the factors drawn, per\n"
           "                  muscle the activation RMS, peak activation and peak force\n"
           "  summary.json    statistics over the samples, and the samples that failed\n"
           "  sweep.journal   the finished samples: a run stopped half-way resumes from it\n\n"
           "  --out DIR           output folder (created)\n"
           "  --threads N         threads of this process (default: every core; 1 per rank\n"
           "                      under mpirun unless given)\n"
           "  --restart           ignore and replace an existing journal instead of resuming\n"
           "  --quiet             no progress lines\n"
           "  --write-model UNIT  write sample UNIT's model to DIR/unitUNIT.json and stop\n"
           "                      (`tlbf so`/`momentarms` on it recompute the row)\n\n"
           "Progress (done/total, rate, time left) goes to stderr.\n");
}

static int launcher_rank(void)
{
    const char *v = getenv("OMPI_COMM_WORLD_RANK");
    if (!v) v = getenv("PMIX_RANK");
    if (!v) v = getenv("PMI_RANK");
    return v ? atoi(v) : 0;
}

/* As cmd_posture.c: a sweep stopped by a signal says where its units are,
 * with write(2), prepared before. */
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
             "tlbf: error: study: the sweep was stopped before the end; the samples it finished "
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
    fprintf(stderr, "tlbf: study: %s\n", buf);
}

static int write_model(const tlbf_study *st, const char *out, long unit)
{
    if (unit < 0 || unit >= tlbf_study_units(st))
        return tlbf_cli_error("study: --write-model %ld: the study has samples 0 to %ld", unit,
                              tlbf_study_units(st) - 1);
    char path[4200];
    snprintf(path, sizeof path, "%s/unit%ld.json", out, unit);
    tlbf_error err = {0};
    tlbf_model_desc d;
    int rc = tlbf_study_model(st, unit, &d, &err);
    if (rc) return tlbf_cli_report(&err);
    rc = tlbf_model_write_json(&d, path, &err);
    tlbf_model_desc_free(&d);
    if (rc) return tlbf_cli_report(&err);
    printf("sample %ld's model: %s\n", unit, path);
    return TLBF_EXIT_OK;
}

static int run(const tlbf_study *st, const char *out, long threads, int restart, int quiet,
               int root)
{
    tlbf_error err = {0};
    char journal[4096], signature[512];
    snprintf(journal, sizeof journal, "%s/sweep.journal", out);
    if (tlbf_study_signature(st, signature, sizeof signature, &err)) return tlbf_cli_report(&err);
    if (root && restart && unlink(journal) && errno != ENOENT)
        return tlbf_cli_error("%s: cannot remove: %s", journal, strerror(errno));
    if (root) catch_stops(journal);
    tlbf_sweep_ops ops;
    tlbf_study_sweep_ops(st, &ops);
    tlbf_sweep_options so = {.threads = (int)threads,
                             .journal = journal,
                             .signature = signature,
                             .use_mpi = 1,
                             .progress = quiet ? NULL : progress};
    if (threads <= 0 && tlbf_sweep_mpi_launched()) so.threads = 1;
    tlbf_sweep_result res;
    int rc = tlbf_sweep_run(tlbf_study_units(st), &ops, &so, &res, &err);
    if (rc) {
        if (res.is_root || !res.ranks) tlbf_cli_report(&err);
        if (root)
            tlbf_cli_note("the finished samples are kept in %s: run again to resume", journal);
        tlbf_sweep_result_free(&res);
        return TLBF_EXIT_FAIL;
    }
    int code = TLBF_EXIT_OK;
    if (res.is_root) {
        if (tlbf_study_write(st, &res, out, &err)) code = tlbf_cli_report(&err);
        for (long u = 0; u < res.n_units; ++u)
            if (res.units[u].code)
                tlbf_cli_error("%s", res.units[u].message ? res.units[u].message : "failed");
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

int tlbf_cmd_study(int argc, char **argv)
{
    tlbf_cli_option o[] = {{"--out", 1, NULL},
                           {"--threads", 1, NULL},
                           {"--restart", 0, NULL},
                           {"--quiet", 0, NULL},
                           {"--write-model", 1, NULL}};
    const char *pos[1];
    int npos = 0, code;
    if (tlbf_cli_begin(argc, argv, o, 5, pos, 1, 1, &npos, help,
                       "study: expected one study file (tlbf study STUDY.json --out DIR)", &code))
        return code;
    if (!o[0].value) {
        tlbf_cli_error("study: --out DIR is required");
        return TLBF_EXIT_USAGE;
    }
    long threads = 0, unit = -1;
    if (o[1].value &&
        (tlbf_cli_int("--threads", o[1].value, &threads) || threads < 1 || threads > 4096)) {
        if (threads < 1 || threads > 4096) tlbf_cli_error("--threads: expected 1 to 4096");
        return TLBF_EXIT_USAGE;
    }
    if (o[4].value && tlbf_cli_int("--write-model", o[4].value, &unit)) return TLBF_EXIT_USAGE;
    if (tlbf_sweep_mpi_launched() && !tlbf_sweep_mpi_built())
        return tlbf_cli_error("study: launched by mpirun, but this tlbf was built without MPI "
                              "(install libopenmpi-dev and rebuild): every rank would run the "
                              "whole study");
    int root = launcher_rank() == 0;
    tlbf_study st;
    tlbf_notes notes = {0};
    tlbf_error err = {0};
    int rc = tlbf_study_read(pos[0], &st, &notes, &err);
    for (int i = 0; root && i < notes.count; ++i)
        tlbf_cli_note("%s", notes.lines[i]);
    tlbf_notes_free(&notes);
    if (rc) return root ? tlbf_cli_report(&err) : TLBF_EXIT_FAIL;
    if (tlbf_cli_make_dirs(o[0].value)) {
        tlbf_study_free(&st);
        return tlbf_cli_error("%s: cannot create the output folder: %s", o[0].value,
                              strerror(errno));
    }
    code = o[4].value ? write_model(&st, o[0].value, unit)
                      : run(&st, o[0].value, threads, o[2].value != NULL, o[3].value != NULL, root);
    tlbf_study_free(&st);
    return code;
}
