/* sweep_cli.c - the command-line side of a sweep (sweep_cli.h). */
#define _POSIX_C_SOURCE 200809L
#include "sweep_cli.h"

#include "cli.h"

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

int tlbf_cli_launcher_rank(void)
{
    const char *v = getenv("OMPI_COMM_WORLD_RANK");
    if (!v) v = getenv("PMIX_RANK");
    if (!v) v = getenv("PMI_RANK");
    return v ? atoi(v) : 0;
}

int tlbf_cli_sweep_check_mpi(const char *cmd)
{
    if (!tlbf_sweep_mpi_launched() || tlbf_sweep_mpi_built()) return 0;
    return tlbf_cli_error("%s: launched by mpirun, but this tlbf was built without MPI (install "
                          "libopenmpi-dev and rebuild): every rank would run the whole sweep",
                          cmd);
}

int tlbf_cli_threads(const char *text, long *threads)
{
    if (tlbf_cli_int("--threads", text, threads)) return TLBF_EXIT_USAGE;
    if (*threads < 1 || *threads > 4096) {
        tlbf_cli_error("--threads: expected 1 to 4096");
        return TLBF_EXIT_USAGE;
    }
    return 0;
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

static void catch_stops(const tlbf_cli_sweep *c, const char *journal)
{
    snprintf(stop_message, sizeof stop_message,
             "tlbf: error: %s: the sweep was stopped before the end; the %s it finished are "
             "kept in %s: run the same command again to resume from them\n",
             c->cmd, c->units, journal);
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
    char buf[256];
    tlbf_sweep_progress_format(p, buf, sizeof buf);
    fprintf(stderr, "tlbf: %s: %s\n", (const char *)user, buf);
}

int tlbf_cli_sweep_run(const tlbf_cli_sweep *c, const char *signature, long n_units,
                       const tlbf_sweep_ops *ops, int root, tlbf_sweep_result *res)
{
    char journal[4096];
    snprintf(journal, sizeof journal, "%s/sweep.journal", c->out);
    memset(res, 0, sizeof *res);
    if (root && c->restart && unlink(journal) && errno != ENOENT)
        return tlbf_cli_error("%s: cannot remove: %s", journal, strerror(errno));
    if (root) catch_stops(c, journal);
    tlbf_sweep_options so = {.threads = (int)c->threads,
                             .journal = journal,
                             .signature = signature,
                             .use_mpi = 1,
                             .progress = c->quiet ? NULL : progress,
                             .progress_user = (void *)c->cmd};
    if (c->threads <= 0 && tlbf_sweep_mpi_launched()) so.threads = 1;
    tlbf_error err = {0};
    if (!tlbf_sweep_run(n_units, ops, &so, res, &err)) return 0;
    if (res->is_root || !res->ranks) tlbf_cli_report(&err);
    if (root)
        tlbf_cli_note("the finished %s are kept in %s: run again to resume", c->units, journal);
    tlbf_sweep_result_free(res);
    return TLBF_EXIT_FAIL;
}

void tlbf_cli_sweep_summary(const tlbf_cli_sweep *c, const tlbf_sweep_result *res)
{
    printf("summary: %ld units (%ld resumed from the journal, %ld computed, %ld failed) on %d "
           "rank%s x %d thread%s in %.3g s; files in %s\n",
           res->n_units, res->resumed, res->n_units - res->resumed, res->failed, res->ranks,
           res->ranks == 1 ? "" : "s", res->threads, res->threads == 1 ? "" : "s",
           res->wall_seconds, c->out);
}
