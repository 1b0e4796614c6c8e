/* posture_run.h - the posture sweep as `tlbf posture` runs it (cli/cmd_posture.c),
 * shared with `tlbf demo`'s Fig. 11 step. */
#ifndef TLBF_CLI_POSTURE_RUN_H
#define TLBF_CLI_POSTURE_RUN_H

/* Run the scenario's sweep into out_dir (created) on `threads` threads
 * (<= 0: every core), writing the files and printing the minima. *monotonic (may be NULL) gets 1 when the minimizing
 * parameter of the first target moves one way over the loads. Returns the
 * exit code of `tlbf posture`. */
int tlbf_cli_posture_run(const char *scenario, const char *out_dir, long threads, int restart,
                         int plot, int quiet, int *monotonic);

#endif
