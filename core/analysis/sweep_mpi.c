/* sweep_mpi.c - the ranks of a sweep (sweep_internal.h): Open MPI when tlbf
 * is built with it (TLBF_HAVE_MPI), one process otherwise. Each finished
 * unit travels to rank 0 as one message of bytes: a header (unit, code,
 * value count, message length), the values as raw doubles (bit for bit),
 * then the message text. */
#define _POSIX_C_SOURCE 200809L
#include "sweep_internal.h"

#include <stdlib.h>
#include <string.h>

int tlbf_sweep_mpi_launched(void)
{
    /* Open MPI's launcher sets the first, PMI/PMIx launchers the others */
    return getenv("OMPI_COMM_WORLD_SIZE") || getenv("PMIX_RANK") || getenv("PMI_RANK");
}

#ifdef TLBF_HAVE_MPI
#include <mpi.h>

#define UNIT_TAG 7

typedef struct unit_header {
    long unit;
    int code, n, message_len, pad;
} unit_header;

static int active; /* MPI was started by the sweep */

int tlbf_sweep_mpi_built(void)
{
    return 1;
}

static int mpi_fail(int mrc, const char *what, tlbf_error *err)
{
    char text[MPI_MAX_ERROR_STRING];
    int len = 0;
    MPI_Error_string(mrc, text, &len);
    return tlbf_error_set(err, TLBF_EIO, "MPI: %s failed: %s", what, text);
}

int sweep_mpi_start(int use_mpi, int *rank, int *ranks, tlbf_error *err)
{
    *rank = 0;
    *ranks = 1;
    if (!use_mpi || !tlbf_sweep_mpi_launched()) return 0;
    int initialized = 0, provided = 0;
    MPI_Initialized(&initialized);
    if (!initialized) {
        /* the threads call MPI one at a time, under the sweep's lock */
        int mrc = MPI_Init_thread(NULL, NULL, MPI_THREAD_SERIALIZED, &provided);
        if (mrc != MPI_SUCCESS) return mpi_fail(mrc, "MPI_Init_thread", err);
        if (provided < MPI_THREAD_SERIALIZED)
            return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                                  "MPI: this MPI library cannot be called from threads "
                                  "(MPI_THREAD_SERIALIZED): run with --threads 1");
    }
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    MPI_Comm_rank(MPI_COMM_WORLD, rank);
    MPI_Comm_size(MPI_COMM_WORLD, ranks);
    active = 1;
    return 0;
}

int sweep_mpi_share_done(int root_rc, unsigned char *done, long n, tlbf_error *err)
{
    if (!active) return root_rc;
    int rank = 0, verdict = root_rc;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    int mrc = MPI_Bcast(&verdict, 1, MPI_INT, 0, MPI_COMM_WORLD);
    if (mrc != MPI_SUCCESS) return mpi_fail(mrc, "MPI_Bcast", err);
    if (verdict) {
        if (rank != 0)
            tlbf_error_set(err, verdict, "rank 0 could not start the sweep (it says why)");
        return verdict;
    }
    for (long off = 0; off < n; off += 1L << 30) {
        int chunk = (int)(n - off < (1L << 30) ? n - off : (1L << 30));
        mrc = MPI_Bcast(done + off, chunk, MPI_UNSIGNED_CHAR, 0, MPI_COMM_WORLD);
        if (mrc != MPI_SUCCESS) return mpi_fail(mrc, "MPI_Bcast", err);
    }
    return 0;
}

int sweep_mpi_send_unit(long unit, const tlbf_sweep_unit *u, tlbf_error *err)
{
    unit_header h = {.unit = unit, .code = u->code, .n = u->n};
    h.message_len = u->message ? (int)strlen(u->message) : 0;
    size_t size = sizeof h + (size_t)u->n * sizeof(double) + (size_t)h.message_len;
    unsigned char *buf = malloc(size);
    if (!buf) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (MPI message)");
    memcpy(buf, &h, sizeof h);
    if (u->n) memcpy(buf + sizeof h, u->values, (size_t)u->n * sizeof(double));
    if (h.message_len)
        memcpy(buf + sizeof h + (size_t)u->n * sizeof(double), u->message, (size_t)h.message_len);
    int mrc = MPI_Send(buf, (int)size, MPI_BYTE, 0, UNIT_TAG, MPI_COMM_WORLD);
    free(buf);
    return mrc == MPI_SUCCESS ? 0 : mpi_fail(mrc, "MPI_Send of a finished unit to rank 0", err);
}

int sweep_mpi_receive_unit(int block, long *unit, tlbf_sweep_unit *u, tlbf_error *err)
{
    if (!active) return 0;
    MPI_Status status;
    int flag = 0, mrc;
    if (block)
        mrc = MPI_Probe(MPI_ANY_SOURCE, UNIT_TAG, MPI_COMM_WORLD, &status), flag = 1;
    else
        mrc = MPI_Iprobe(MPI_ANY_SOURCE, UNIT_TAG, MPI_COMM_WORLD, &flag, &status);
    if (mrc != MPI_SUCCESS)
        return mpi_fail(mrc, "waiting for the other ranks (did one of them die?)", err);
    if (!flag) return 0;
    int size = 0;
    MPI_Get_count(&status, MPI_BYTE, &size);
    unsigned char *buf = malloc(size > 0 ? (size_t)size : 1);
    if (!buf) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (MPI message)");
    mrc = MPI_Recv(buf, size, MPI_BYTE, status.MPI_SOURCE, UNIT_TAG, MPI_COMM_WORLD,
                   MPI_STATUS_IGNORE);
    unit_header h;
    if (mrc != MPI_SUCCESS || (size_t)size < sizeof h) {
        free(buf);
        return mrc != MPI_SUCCESS ? mpi_fail(mrc, "MPI_Recv", err)
                                  : tlbf_error_set(err, TLBF_EIO, "MPI: short unit message");
    }
    memcpy(&h, buf, sizeof h);
    memset(u, 0, sizeof *u);
    *unit = h.unit;
    u->code = h.code;
    u->n = h.n;
    u->values = malloc((size_t)(h.n > 0 ? h.n : 1) * sizeof(double));
    if (h.message_len) u->message = calloc((size_t)h.message_len + 1, 1);
    if (!u->values || (h.message_len && !u->message)) {
        free(buf);
        free(u->values);
        free(u->message);
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (MPI message)");
    }
    if (h.n) memcpy(u->values, buf + sizeof h, (size_t)h.n * sizeof(double));
    if (h.message_len)
        memcpy(u->message, buf + sizeof h + (size_t)h.n * sizeof(double), (size_t)h.message_len);
    free(buf);
    return 1;
}

int sweep_mpi_finish(tlbf_error *err)
{
    if (!active) return 0;
    active = 0;
    int mrc = MPI_Barrier(MPI_COMM_WORLD);
    MPI_Finalize();
    return mrc == MPI_SUCCESS ? 0 : mpi_fail(mrc, "MPI_Barrier at the end of the sweep", err);
}

#else /* one process: no ranks */

int tlbf_sweep_mpi_built(void)
{
    return 0;
}

int sweep_mpi_start(int use_mpi, int *rank, int *ranks, tlbf_error *err)
{
    (void)use_mpi;
    (void)err;
    *rank = 0;
    *ranks = 1;
    return 0;
}

int sweep_mpi_share_done(int root_rc, unsigned char *done, long n, tlbf_error *err)
{
    (void)done;
    (void)n;
    (void)err;
    return root_rc;
}

int sweep_mpi_send_unit(long unit, const tlbf_sweep_unit *u, tlbf_error *err)
{
    (void)unit;
    (void)u;
    return tlbf_error_set(err, TLBF_EUNSUPPORTED, "tlbf was built without MPI");
}

int sweep_mpi_receive_unit(int block, long *unit, tlbf_sweep_unit *u, tlbf_error *err)
{
    (void)block;
    (void)unit;
    (void)u;
    (void)err;
    return 0;
}

int sweep_mpi_finish(tlbf_error *err)
{
    (void)err;
    return 0;
}
#endif
