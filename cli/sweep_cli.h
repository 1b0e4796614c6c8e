/* sweep_cli.h - what `tlbf posture` and `tlbf study` share around the sweep
 * engine (tlbf_sweep_run, docs/scaling.md): the launcher's rank, the MPI check,
 * --threads, the journal, a stop by a signal, progress and the summary line. */
#ifndef TLBF_SWEEP_CLI_H
#define TLBF_SWEEP_CLI_H

#include "tlbf_analysis.h"

typedef struct tlbf_cli_sweep {
    const char *cmd;   /* "posture": messages and progress lines */
    const char *units; /* what a unit is called in messages: "units", "samples" */
    const char *out;   /* output folder; the journal is DIR/sweep.journal */
    long threads;      /* 0: every core (one per rank under mpirun) */
    int restart;       /* remove the journal first instead of resuming */
    int quiet;         /* no progress lines */
} tlbf_cli_sweep;

/* This process's MPI rank from the launcher's environment (0 without one),
 * known before MPI starts: only rank 0 prints. */
int tlbf_cli_launcher_rank(void);

/* Launched by mpirun but built without MPI: the error printed, non-zero returned. */
int tlbf_cli_sweep_check_mpi(const char *cmd);

/* --threads N: 1 to 4096 (the error printed; returns TLBF_EXIT_USAGE). */
int tlbf_cli_threads(const char *text, long *threads);

/* Run the sweep. 0: res filled (the caller frees it); else the error is reported
 * (on rank 0), the note says where the finished units are, res is freed and
 * TLBF_EXIT_FAIL returned. */
int tlbf_cli_sweep_run(const tlbf_cli_sweep *c, const char *signature, long n_units,
                       const tlbf_sweep_ops *ops, int root, tlbf_sweep_result *res);

/* "summary: N units (R resumed ..., C computed, F failed) on ... in T s; files in DIR" */
void tlbf_cli_sweep_summary(const tlbf_cli_sweep *c, const tlbf_sweep_result *res);

#endif
