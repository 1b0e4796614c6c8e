/* sweep_internal.h - what sweep.c (threads, journal) and sweep_mpi.c (ranks)
 * share; private to core/analysis. Without MPI the rank functions are the
 * one-process ones. */
#ifndef TLBF_SWEEP_INTERNAL_H
#define TLBF_SWEEP_INTERNAL_H

#include "tlbf_analysis.h"

/* Start MPI when asked and launched (*rank, *ranks; 0 and 1 otherwise). */
int sweep_mpi_start(int use_mpi, int *rank, int *ranks, tlbf_error *err);
/* Rank 0's verdict (its return code so far) and done mask (n bytes) to
 * every rank; returns the verdict on every rank (the others' err says so). */
int sweep_mpi_share_done(int root_rc, unsigned char *done, long n, tlbf_error *err);
/* A non-root rank sends a finished unit to rank 0. */
int sweep_mpi_send_unit(long unit, const tlbf_sweep_unit *u, tlbf_error *err);
/* On rank 0: receive one unit if one has arrived (block: wait for one).
 * Returns 1 with *unit and *u filled, 0 when none was waiting. */
int sweep_mpi_receive_unit(int block, long *unit, tlbf_sweep_unit *u, tlbf_error *err);
/* The sweep's end on every rank (a barrier, then MPI_Finalize). */
int sweep_mpi_finish(tlbf_error *err);

#endif
