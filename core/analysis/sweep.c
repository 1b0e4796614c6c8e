/* sweep.c - independent work units on threads, with a journal to resume from
 * (tlbf_analysis.h, "sweeps"; docs/scaling.md). The ranks are sweep_mpi.c's.
 *
 * The journal is text: a head line naming the signature, then one line per
 * finished unit, "unit<TAB>code<TAB>n<TAB>v1 ... vn<TAB>message", the
 * values as C99 hexadecimal floats so they read back bit for bit. A last
 * line without its newline (the run was killed while writing it) is left
 * out and the unit runs again. */
#define _POSIX_C_SOURCE 200809L
#include "sweep_internal.h"

#include <cblas.h>
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define JOURNAL_HEAD "tlbf-sweep-journal 1\t"

static double now_seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

void tlbf_sweep_progress_format(const tlbf_sweep_progress *p, char *buf, size_t size)
{
    double pct = p->total > 0 ? 100.0 * (double)p->done / (double)p->total : 100.0;
    char left[64];
    if (isfinite(p->seconds_left))
        snprintf(left, sizeof left, "about %.0f s left", ceil(p->seconds_left));
    else
        snprintf(left, sizeof left, "time left not known yet");
    snprintf(buf, size, "%ld/%ld units (%.0f%%), %.3g units/s, %s", p->done, p->total, pct, p->rate,
             left);
}

static void unit_clear(tlbf_sweep_unit *u)
{
    free(u->message);
    free(u->values);
    memset(u, 0, sizeof *u);
}

void tlbf_sweep_result_free(tlbf_sweep_result *res)
{
    if (!res) return;
    for (long i = 0; res->units && i < res->n_units; ++i)
        unit_clear(&res->units[i]);
    free(res->units);
    memset(res, 0, sizeof *res);
}

/* ------------------------------------------------------------ journal */

/* Parse one unit line (without its newline); 0 when well formed. */
static int parse_unit_line(char *line, long n_units, long *unit, tlbf_sweep_unit *u)
{
    char *p = line, *end;
    errno = 0;
    *unit = strtol(p, &end, 10);
    if (end == p || *end != '\t' || *unit < 0 || *unit >= n_units) return -1;
    p = end + 1;
    long code = strtol(p, &end, 10);
    if (end == p || *end != '\t') return -1;
    p = end + 1;
    long n = strtol(p, &end, 10);
    if (end == p || *end != '\t' || n < 0 || n > 100000000L) return -1;
    p = end + 1;
    memset(u, 0, sizeof *u);
    u->code = (int)code;
    u->n = (int)n;
    u->values = malloc((size_t)(n > 0 ? n : 1) * sizeof *u->values);
    if (!u->values) return -1;
    for (long k = 0; k < n; ++k) {
        u->values[k] = strtod(p, &end);
        if (end == p) {
            unit_clear(u);
            return -1;
        }
        p = end;
        if (*p == ' ') ++p;
    }
    if (*p != '\t') {
        unit_clear(u);
        return -1;
    }
    if (p[1]) u->message = tlbf_strdup(p + 1);
    return 0;
}

/* Read an existing journal into res->units; *done[i] = 1 for each unit in it. */
static int journal_read(const char *path, const char *signature, tlbf_sweep_result *res,
                        unsigned char *done, tlbf_error *err)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return errno == ENOENT
            ? 0
            : tlbf_error_set(err, TLBF_EIO, "%s: cannot open: %s", path, strerror(errno));
    char *line = NULL;
    size_t cap = 0;
    ssize_t len;
    int rc = 0, lineno = 0;
    while (!rc && (len = getline(&line, &cap, f)) >= 0) {
        ++lineno;
        if (len == 0 || line[len - 1] != '\n') break; /* cut short: that unit runs again */
        line[len - 1] = 0;
        if (lineno == 1) {
            if (strncmp(line, JOURNAL_HEAD, strlen(JOURNAL_HEAD)) != 0 ||
                strcmp(line + strlen(JOURNAL_HEAD), signature ? signature : "") != 0)
                rc = tlbf_error_set(err, TLBF_EINVAL,
                                    "%s: this journal was written by a different sweep (another "
                                    "scenario or other options): remove it to start afresh, or "
                                    "use another output folder",
                                    path);
            continue;
        }
        long unit;
        tlbf_sweep_unit u;
        if (parse_unit_line(line, res->n_units, &unit, &u))
            rc = tlbf_error_set(err, TLBF_EPARSE, "%s:%d: not a unit record of this sweep", path,
                                lineno);
        else if (done[unit])
            unit_clear(&u);
        else {
            res->units[unit] = u;
            done[unit] = 1;
            ++res->resumed;
        }
    }
    free(line);
    fclose(f);
    return rc;
}

static int journal_open(const char *path, const char *signature, FILE **out, tlbf_error *err)
{
    FILE *f = fopen(path, "a+");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot write: %s", path, strerror(errno));
    fseek(f, 0, SEEK_END);
    if (ftell(f) == 0) {
        fprintf(f, "%s%s\n", JOURNAL_HEAD, signature ? signature : "");
        fflush(f);
    }
    *out = f;
    return 0;
}

static int journal_append(FILE *f, const char *path, long unit, const tlbf_sweep_unit *u,
                          tlbf_error *err)
{
    fprintf(f, "%ld\t%d\t%d\t", unit, u->code, u->n);
    for (int k = 0; k < u->n; ++k)
        fprintf(f, k ? " %a" : "%a", u->values[k]);
    fputc('\t', f);
    for (const char *m = u->message; m && *m; ++m)
        fputc(*m == '\n' || *m == '\t' || *m == '\r' ? ' ' : *m, f);
    fputc('\n', f);
    if (fflush(f) != 0)
        return tlbf_error_set(err, TLBF_EIO, "%s: cannot write: %s", path, strerror(errno));
    return 0;
}

/* ------------------------------------------------------------ threads */

typedef struct sweep_run {
    const tlbf_sweep_ops *ops;
    const tlbf_sweep_options *opt;
    tlbf_sweep_result *res;
    pthread_mutex_t lock; /* the counter, the results, the journal and every MPI call */
    long *pending;        /* on rank 0: the units nobody has finished, in unit order */
    long n_pending, next; /* next: the counter every thread of every rank draws from */
    long done, total, computed_here;
    int remote_threads; /* on rank 0: the other ranks' threads, each told "no more" once */
    FILE *journal;
    double t0, last_report;
    int rc; /* the first sweep-level failure */
    tlbf_error err;
} sweep_run;

static void report(sweep_run *r, int force)
{
    if (!r->opt->progress || !r->res->is_root) return;
    double t = now_seconds(),
           interval = r->opt->progress_interval > 0 ? r->opt->progress_interval : 1.0;
    if (!force && t - r->last_report < interval) return;
    r->last_report = t;
    tlbf_sweep_progress p = {.done = r->done, .total = r->total, .resumed = r->res->resumed};
    p.wall_seconds = t - r->t0;
    long ran = r->done - r->res->resumed;
    p.rate = p.wall_seconds > 0 ? (double)ran / p.wall_seconds : 0;
    p.seconds_left = p.rate > 0 ? (double)(r->total - r->done) / p.rate : INFINITY;
    if (r->done == r->total) p.seconds_left = 0;
    r->opt->progress(r->opt->progress_user, &p);
}

/* Keep a finished unit on the root (the journal first). Under the lock. */
static void keep_unit(sweep_run *r, long unit, tlbf_sweep_unit *u)
{
    if (r->journal && !r->rc) {
        r->rc = journal_append(r->journal, r->opt->journal, unit, u, &r->err);
    }
    if (u->code) ++r->res->failed;
    r->res->units[unit] = *u;
    memset(u, 0, sizeof *u);
    ++r->done;
    report(r, 0);
}

/* The next pending unit from rank 0's counter (-1: none left, or the sweep
 * failed). Under the lock. */
static long draw_unit(sweep_run *r)
{
    return !r->rc && r->next < r->n_pending ? r->pending[r->next++] : -1;
}

/* Hand in the unit just finished (u NULL: none yet) and get the next one
 * (-1: no more). On rank 0 from the counter; on another rank from rank 0. */
static long next_unit(sweep_run *r, long unit, tlbf_sweep_unit *u)
{
    long next = -1;
    pthread_mutex_lock(&r->lock);
    if (u) ++r->computed_here;
    if (r->res->is_root) {
        if (u) keep_unit(r, unit, u);
        next = draw_unit(r);
    } else if (!r->rc) {
        int rc = sweep_mpi_request(unit, u, &next, &r->err);
        if (rc) r->rc = rc, next = -1;
    }
    if (u) unit_clear(u);
    pthread_mutex_unlock(&r->lock);
    return next;
}

typedef struct worker_arg {
    sweep_run *run;
    void *worker;
} worker_arg;

static void *worker_main(void *arg)
{
    worker_arg *w = arg;
    sweep_run *r = w->run;
    for (long unit = next_unit(r, -1, NULL); unit >= 0;) {
        tlbf_sweep_unit u = {0};
        tlbf_error e = {0};
        int rc = r->ops->run(r->ops->user, w->worker, unit, &u, &e);
        if (rc) {
            u.code = rc;
            free(u.message);
            u.message = tlbf_strdup(e.message[0] ? e.message : tlbf_strerror(rc));
        }
        unit = next_unit(r, unit, &u);
    }
    return NULL;
}

/* Rank 0's dealer: answers the other ranks' requests, keeping the units they
 * carry, until every other thread has been told there are no more. It polls
 * (MPI_Iprobe, then a 1 ms sleep) rather than blocking in MPI_Probe, which
 * Open MPI implements by spinning: a core taken from the units. */
static void *dealer_main(void *arg)
{
    sweep_run *r = arg;
    const struct timespec pause = {0, 1000000};
    int told = 0;
    while (told < r->remote_threads) {
        pthread_mutex_lock(&r->lock);
        int source = 0, got = 0;
        long unit = -1;
        tlbf_sweep_unit u = {0};
        tlbf_error e = {0};
        got = sweep_mpi_poll_request(&source, &unit, &u, &e);
        if (got > 0) {
            if (unit >= 0 && unit < r->total) keep_unit(r, unit, &u);
            unit_clear(&u);
            if (unit == SWEEP_LEAVING) {
                ++told;
            } else {
                long next = draw_unit(r);
                int rc = sweep_mpi_reply(source, next, &e);
                if (rc) got = rc;
                told += next < 0;
            }
        }
        if (got < 0 && !r->rc) r->rc = got, r->err = e;
        int stop = got < 0;
        pthread_mutex_unlock(&r->lock);
        if (stop) break; /* MPI failed: nobody can be told any more */
        if (got == 0) nanosleep(&pause, NULL);
    }
    return NULL;
}

static int default_threads(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n > 0 ? (int)n : 1;
}

/* This process's workers: as asked (every core by default), no more than
 * there are pending units, at least one. */
static int thread_count(const sweep_run *r)
{
    int T = r->opt->threads > 0 ? r->opt->threads : default_threads();
    if (T > r->n_pending) T = (int)r->n_pending;
    return T > 0 ? T : 1;
}

static void fail_run(sweep_run *r, int rc, const tlbf_error *err)
{
    pthread_mutex_lock(&r->lock);
    if (!r->rc) r->rc = rc, r->err = *err;
    pthread_mutex_unlock(&r->lock);
}

/* Create the workers and run the units on them (with rank 0's dealer when
 * other ranks ask for units). Threads that rank 0 counted on but that did
 * not start (a worker that could not be created) tell it they leave. */
static int run_threads(sweep_run *r, int T, tlbf_error *err)
{
    r->res->threads = T;
    worker_arg *args = calloc((size_t)T, sizeof *args);
    pthread_t *tid = calloc((size_t)T, sizeof *tid), dealer;
    int rc = args && tid ? 0 : tlbf_error_set(err, TLBF_ENOMEM, "out of memory (sweep threads)");
    int created = 0, started = 0, dealing = 0;
    for (; !rc && created < T; ++created) {
        args[created].run = r;
        rc = r->ops->worker_create(r->ops->user, &args[created].worker, err);
        if (rc) break;
    }
    if (rc) fail_run(r, rc, err); /* rank 0 tells the others there is nothing for them */
    if (r->remote_threads > 0) {
        if (pthread_create(&dealer, NULL, dealer_main, r) == 0)
            dealing = 1;
        else if (!rc)
            rc = tlbf_error_set(err, TLBF_ENOMEM, "cannot start the sweep's dealer thread");
    }
    for (; !rc && started < T && r->n_pending > 0; ++started)
        if (pthread_create(&tid[started], NULL, worker_main, &args[started]) != 0) {
            tlbf_error e = {0};
            fail_run(r, tlbf_error_set(&e, TLBF_ENOMEM, "cannot start sweep thread %d", started + 1),
                     &e);
            break; /* the threads started finish what they hold */
        }
    for (int k = started; !r->res->is_root && r->n_pending > 0 && k < T; ++k) {
        tlbf_error e = {0};
        pthread_mutex_lock(&r->lock);
        if (sweep_mpi_leave(&e) && !r->rc) r->rc = TLBF_EIO, r->err = e;
        pthread_mutex_unlock(&r->lock);
    }
    for (int k = 0; k < started; ++k)
        pthread_join(tid[k], NULL);
    if (dealing) pthread_join(dealer, NULL);
    for (int k = 0; k < created; ++k)
        if (args[k].worker) r->ops->worker_free(r->ops->user, args[k].worker);
    free(args);
    free(tid);
    return rc;
}

/* On rank 0: the units nobody has finished, in unit order. */
static int list_pending(sweep_run *r, const unsigned char *done, long n_units, tlbf_error *err)
{
    r->pending = malloc((size_t)(n_units > 0 ? n_units : 1) * sizeof *r->pending);
    if (!r->pending) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (sweep units)");
    for (long i = 0; i < n_units; ++i)
        if (!done[i]) r->pending[r->n_pending++] = i;
    return 0;
}

int tlbf_sweep_run(long n_units, const tlbf_sweep_ops *ops, const tlbf_sweep_options *opt,
                   tlbf_sweep_result *res, tlbf_error *err)
{
    memset(res, 0, sizeof *res);
    res->n_units = n_units;
    if (n_units < 0) return tlbf_error_set(err, TLBF_EINVAL, "sweep of %ld units", n_units);
    /* BLAS on one thread: the parallelism is the units', and OpenBLAS's own
     * threads would change the summation order, and so the last bits, with
     * the cores it finds (mpirun's binding, another machine) */
    openblas_set_num_threads(1);
    sweep_run r = {.ops = ops, .opt = opt, .res = res, .total = n_units};
    pthread_mutex_init(&r.lock, NULL);
    r.t0 = r.last_report = now_seconds();
    unsigned char *done = calloc((size_t)(n_units > 0 ? n_units : 1), 1);
    int rc = done ? 0 : tlbf_error_set(err, TLBF_ENOMEM, "out of memory (sweep)");
    if (!rc) rc = sweep_mpi_start(opt->use_mpi, &res->rank, &res->ranks, err);
    res->is_root = res->rank == 0;
    int mpi_started = !rc;
    if (!rc && res->is_root) {
        res->units = calloc((size_t)(n_units > 0 ? n_units : 1), sizeof *res->units);
        if (!res->units) rc = tlbf_error_set(err, TLBF_ENOMEM, "out of memory (sweep results)");
        if (!rc && opt->journal) rc = journal_read(opt->journal, opt->signature, res, done, err);
        if (!rc && opt->journal) rc = journal_open(opt->journal, opt->signature, &r.journal, err);
        for (long i = 0; !rc && i < n_units; ++i)
            if (done[i] && res->units[i].code) ++res->failed;
    }
    if (!rc && res->is_root) rc = list_pending(&r, done, n_units, err);
    /* every rank learns the root's verdict and how many units are pending */
    if (mpi_started && res->ranks > 1) rc = sweep_mpi_share_start(rc, &r.n_pending, err);
    r.done = res->resumed;
    int T = thread_count(&r);
    if (!rc && res->ranks > 1)
        rc = sweep_mpi_count_threads(res->is_root || !r.n_pending ? 0 : T, &r.remote_threads,
                                     err);
    if (!rc) {
        report(&r, 1);
        rc = run_threads(&r, T, err);
    }
    if (!rc && r.rc) {
        rc = r.rc;
        *err = r.err;
    }
    if (!rc) report(&r, 1);
    res->computed = r.computed_here;
    res->wall_seconds = now_seconds() - r.t0;
    if (r.journal) fclose(r.journal);
    if (mpi_started) {
        tlbf_error e2;
        int rc2 = sweep_mpi_finish(&e2);
        if (!rc && rc2) rc = rc2, *err = e2;
    }
    free(r.pending);
    free(done);
    pthread_mutex_destroy(&r.lock);
    return rc;
}

/* FNV-1a, hand-written: a few lines, and no library offers it */
int sweep_hash_file(const char *path, unsigned long long *h, tlbf_error *err)
{
    FILE *f = fopen(path, "rb");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot open: %s", path, strerror(errno));
    int ch;
    while ((ch = fgetc(f)) != EOF) {
        *h ^= (unsigned char)ch;
        *h *= 1099511628211ULL;
    }
    fclose(f);
    return 0;
}
