/* sweep_mpi.c - the ranks of a sweep (sweep_internal.h): Open MPI when tlbf
 * is built with it (TLBF_HAVE_MPI), one process otherwise. A request to
 * rank 0 is one message of bytes: a header (unit, code, value count,
 * message length; unit -1 when it carries no unit), the values as raw
 * doubles (bit for bit), then the message text. The answer is one long: the
 * next unit, or -1. */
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

#define UNIT_TAG 7 /* a request to rank 0, with the unit it finished */
#define NEXT_TAG 8 /* rank 0's answer: the next unit */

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

int sweep_mpi_share_start(int root_rc, long *pending, tlbf_error *err)
{
    if (!active) return root_rc;
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    long msg[2] = {root_rc, *pending};
    int mrc = MPI_Bcast(msg, 2, MPI_LONG, 0, MPI_COMM_WORLD);
    if (mrc != MPI_SUCCESS) return mpi_fail(mrc, "MPI_Bcast", err);
    int verdict = (int)msg[0];
    *pending = msg[1];
    if (verdict && rank != 0)
        tlbf_error_set(err, verdict, "rank 0 could not start the sweep (it says why)");
    return verdict;
}

int sweep_mpi_count_threads(int threads, int *others, tlbf_error *err)
{
    *others = 0;
    if (!active) return 0;
    int mrc = MPI_Reduce(&threads, others, 1, MPI_INT, MPI_SUM, 0, MPI_COMM_WORLD);
    return mrc == MPI_SUCCESS ? 0 : mpi_fail(mrc, "MPI_Reduce of the thread counts", err);
}

int sweep_mpi_request(long unit, const tlbf_sweep_unit *u, long *next, tlbf_error *err)
{
    static const tlbf_sweep_unit none = {0};
    if (!u) u = &none, unit = -1;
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
    if (mrc != MPI_SUCCESS) return mpi_fail(mrc, "MPI_Send of a finished unit to rank 0", err);
    mrc = MPI_Recv(next, 1, MPI_LONG, 0, NEXT_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    return mrc == MPI_SUCCESS ? 0 : mpi_fail(mrc, "MPI_Recv of the next unit from rank 0", err);
}

int sweep_mpi_leave(tlbf_error *err)
{
    unit_header h = {.unit = SWEEP_LEAVING};
    int mrc = MPI_Send(&h, (int)sizeof h, MPI_BYTE, 0, UNIT_TAG, MPI_COMM_WORLD);
    return mrc == MPI_SUCCESS ? 0 : mpi_fail(mrc, "MPI_Send to rank 0", err);
}

int sweep_mpi_poll_request(int *source, long *unit, tlbf_sweep_unit *u, tlbf_error *err)
{
    if (!active) return 0;
    MPI_Status status;
    int flag = 0;
    int mrc = MPI_Iprobe(MPI_ANY_SOURCE, UNIT_TAG, MPI_COMM_WORLD, &flag, &status);
    if (mrc != MPI_SUCCESS)
        return mpi_fail(mrc, "waiting for the other ranks (did one of them die?)", err);
    if (!flag) return 0;
    int size = 0;
    MPI_Get_count(&status, MPI_BYTE, &size);
    unsigned char *buf = malloc(size > 0 ? (size_t)size : 1);
    if (!buf) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (MPI message)");
    *source = status.MPI_SOURCE;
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
    if (h.unit < 0) {
        free(buf);
        return 1;
    }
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

int sweep_mpi_reply(int source, long next, tlbf_error *err)
{
    int mrc = MPI_Send(&next, 1, MPI_LONG, source, NEXT_TAG, MPI_COMM_WORLD);
    return mrc == MPI_SUCCESS ? 0 : mpi_fail(mrc, "MPI_Send of the next unit to a rank", err);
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

int sweep_mpi_share_start(int root_rc, long *pending, tlbf_error *err)
{
    (void)pending;
    (void)err;
    return root_rc;
}

int sweep_mpi_count_threads(int threads, int *others, tlbf_error *err)
{
    (void)threads;
    (void)err;
    *others = 0;
    return 0;
}

int sweep_mpi_request(long unit, const tlbf_sweep_unit *u, long *next, tlbf_error *err)
{
    (void)unit;
    (void)u;
    *next = -1;
    return tlbf_error_set(err, TLBF_EUNSUPPORTED, "tlbf was built without MPI");
}

int sweep_mpi_leave(tlbf_error *err)
{
    return tlbf_error_set(err, TLBF_EUNSUPPORTED, "tlbf was built without MPI");
}

int sweep_mpi_poll_request(int *source, long *unit, tlbf_sweep_unit *u, tlbf_error *err)
{
    (void)source;
    (void)unit;
    (void)u;
    (void)err;
    return 0;
}

int sweep_mpi_reply(int source, long next, tlbf_error *err)
{
    (void)source;
    (void)next;
    return tlbf_error_set(err, TLBF_EUNSUPPORTED, "tlbf was built without MPI");
}

int sweep_mpi_finish(tlbf_error *err)
{
    (void)err;
    return 0;
}
#endif
