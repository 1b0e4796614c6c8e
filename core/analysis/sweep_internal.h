/* sweep_internal.h - what sweep.c (threads, journal) and sweep_mpi.c (ranks)
 * share; private to core/analysis. Without MPI the rank functions are the
 * one-process ones.
 *
 * The ranks self-schedule (docs/scaling.md): rank 0 holds the one counter of
 * pending units. Every thread of another rank sends rank 0 a request that
 * carries the unit it has just finished (none on its first request) and
 * waits for the number of its next unit (-1: no more). Rank 0 answers from
 * a dealer thread beside its own computing threads. */
#ifndef TLBF_SWEEP_INTERNAL_H
#define TLBF_SWEEP_INTERNAL_H

#include "tlbf_analysis.h"

/* Start MPI when asked and launched (*rank, *ranks; 0 and 1 otherwise). */
int sweep_mpi_start(int use_mpi, int *rank, int *ranks, tlbf_error *err);
/* Rank 0's verdict (its return code so far) and its count of pending units
 * (*pending, set on rank 0) to every rank; returns the verdict on every rank
 * (the others' err says so). */
int sweep_mpi_share_start(int root_rc, long *pending, tlbf_error *err);
/* The sum of the other ranks' requesting threads, on rank 0 (each rank
 * gives its own count in `threads`; 0 on rank 0). */
int sweep_mpi_count_threads(int threads, int *others, tlbf_error *err);
/* Another rank: send the finished unit (u NULL: none yet) and wait for the
 * next unit's number (*next; -1: no more). */
int sweep_mpi_request(long unit, const tlbf_sweep_unit *u, long *next, tlbf_error *err);
/* Another rank: one of its threads counted by sweep_mpi_count_threads will
 * not ask for units (it could not start). */
int sweep_mpi_leave(tlbf_error *err);
#define SWEEP_LEAVING (-2L) /* the unit of a leaving thread's request */
/* On rank 0: take one request if one has arrived. Returns 1 with *source,
 * *unit (-1 when it carries none, SWEEP_LEAVING) and *u filled, 0 when none was waiting. */
int sweep_mpi_poll_request(int *source, long *unit, tlbf_sweep_unit *u, tlbf_error *err);
/* On rank 0: answer a request with the next unit (-1: no more). */
int sweep_mpi_reply(int source, long next, tlbf_error *err);
/* The sweep's end on every rank (a barrier, then MPI_Finalize). */
int sweep_mpi_finish(tlbf_error *err);

/* The journal signature's fingerprint of the files a sweep reads: FNV-1a over
 * their bytes (not a security measure), starting from SWEEP_HASH_START. */
#define SWEEP_HASH_START 1469598103934665603ULL
int sweep_hash_file(const char *path, unsigned long long *h, tlbf_error *err);

#endif
