/* tlbf_bench.h - what every benchmark measures and records the same way
 * (docs/benchmarks.md): time per operation, instructions per operation from
 * the CPU's counters (perf_event_open, user space) when the kernel gives them,
 * instructions per operation from callgrind when run under it, and a JSON
 * record with the machine, the load and the commit beside the figures.
 *
 * A measured region:
 *     tlbf_bench_mark m = tlbf_bench_start(b);
 *     for (...) op();
 *     tlbf_bench_sample s = tlbf_bench_stop(b, &m);   (s.us, s.instructions)
 * In callgrind mode the program runs under
 *     valgrind --tool=callgrind --collect-atstart=no --callgrind-out-file=DIR/callgrind.out.%p
 * with TLBF_CALLGRIND_DIR=DIR; start/stop switch callgrind's collection on
 * and off, and tlbf_bench_dump(b, "region") returns the instructions counted
 * since the previous dump (callgrind writes them to DIR/callgrind.out.PID.N,
 * which is read back). Libraries print nothing: the benchmarks do. */
#ifndef TLBF_BENCH_H
#define TLBF_BENCH_H

#include "tlbf_base.h"

#include <jansson.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum tlbf_bench_mode {
    TLBF_BENCH_TIMING = 0, /* full sizes, repeated for stable medians */
    TLBF_BENCH_QUICK,      /* smallest run that exercises every region (tests) */
    TLBF_BENCH_CALLGRIND   /* fixed, small repetition counts; no time-based loops */
} tlbf_bench_mode;

const char *tlbf_bench_mode_name(tlbf_bench_mode m);

/* The mode from the benchmark's flags; TLBF_BENCH_CALLGRIND=1 in the
 * environment selects callgrind mode too. */
tlbf_bench_mode tlbf_bench_mode_select(int callgrind_flag, int quick_flag);

typedef struct tlbf_bench {
    char name[64];
    tlbf_bench_mode mode;
    int under_valgrind;    /* running under valgrind (callgrind counts available) */
    int perf_fd;           /* instructions counter, -1 when not available */
    char perf_status[256]; /* "supported" or "not supported: <why>" */
    char callgrind_status[2048];
    char callgrind_dir[1024];
    int callgrind_dumps; /* dumps made so far (file suffix .N) */
    double load_start[3];
    char date[32];
    json_t *root;    /* owned; figures and parameters go here */
    json_t *figures; /* borrowed from root */
} tlbf_bench;

/* Opens the record: machine, date, load at start, commit, build type, the
 * instruction counter. Fails only on allocation failure. */
int tlbf_bench_open(tlbf_bench *b, const char *name, tlbf_bench_mode mode, tlbf_error *err);
void tlbf_bench_close(tlbf_bench *b);

/* Benchmark-specific inputs (sizes, iteration counts, model path): add to
 * this object with jansson. */
json_t *tlbf_bench_parameters(tlbf_bench *b);

typedef struct tlbf_bench_mark {
    double t0;
} tlbf_bench_mark;

typedef struct tlbf_bench_sample {
    double us;           /* wall time of the region, microseconds */
    double instructions; /* user-space instructions retired (perf), NAN if unavailable */
} tlbf_bench_sample;

/* b may be NULL: time only. */
tlbf_bench_mark tlbf_bench_start(tlbf_bench *b);
tlbf_bench_sample tlbf_bench_stop(tlbf_bench *b, const tlbf_bench_mark *m);

/* Callgrind: instructions collected since the previous dump, written under
 * the name `region`; NAN when not running under valgrind or the dump file
 * cannot be read (the reason goes to callgrind_status). */
double tlbf_bench_dump(tlbf_bench *b, const char *region);

/* Median and 95th percentile (linear interpolation) of v[0..n-1]; v is sorted
 * in place. NAN for n = 0. */
double tlbf_bench_quantile(double *v, int n, double q);

/* One measured quantity. Every number is NAN when not measured; ratios left
 * NAN are computed from the peer's figures when the peer is named and was
 * added before. */
typedef struct tlbf_bench_figure {
    const char *name; /* e.g. "realize_acceleration" */
    const char *per;  /* what one operation is: "call", "QP solve", "simulated second" */
    long ops;         /* operations measured (per sample in timing mode) */
    double median_us, p95_us;
    const char *peer;              /* name of the figure the ratios are taken to, or NULL */
    double time_ratio;             /* median_us / peer's median_us */
    double perf_instructions;      /* per operation */
    double callgrind_instructions; /* per operation */
    double perf_ratio, callgrind_ratio;
} tlbf_bench_figure;

void tlbf_bench_figure_init(tlbf_bench_figure *f, const char *name, const char *per);
/* Adds f to the record (ratios filled in from the peer where left NAN) and
 * returns the completed copy in *f. */
int tlbf_bench_add(tlbf_bench *b, tlbf_bench_figure *f, tlbf_error *err);
/* Adds to figure `name` its ratios to figure `to` (time, perf and callgrind
 * instructions) under "ratios_to": {"<to>": {...}}; both must be added. */
int tlbf_bench_add_ratio(tlbf_bench *b, const char *name, const char *to, tlbf_error *err);
/* The figure named `name` added before, or 0 when there is none. */
int tlbf_bench_find(const tlbf_bench *b, const char *name, tlbf_bench_figure *out);

/* The samples of one quantity: time and perf instructions per operation of
 * each measured region, and the callgrind instructions of its dumps. */
typedef struct tlbf_bench_series {
    double *us, *instructions; /* per operation, one entry per region */
    int n, cap;
    long ops;            /* operations per region (the last one pushed) */
    double callgrind_ir; /* summed over dumps */
    long callgrind_ops;
} tlbf_bench_series;

/* Room for `cap` regions (allocated once, before measuring). */
int tlbf_bench_series_init(tlbf_bench_series *s, int cap, tlbf_error *err);
void tlbf_bench_series_free(tlbf_bench_series *s);
/* Records a region of `ops` operations (dropped when the series is full). */
void tlbf_bench_series_push(tlbf_bench_series *s, const tlbf_bench_sample *x, long ops);
/* Adds a callgrind dump of `ops` operations (NAN instructions are ignored). */
void tlbf_bench_series_callgrind(tlbf_bench_series *s, double instructions, long ops);
/* Median and p95 of the time, median of the perf instructions, mean
 * callgrind instructions per operation. */
void tlbf_bench_series_summary(const tlbf_bench_series *s, tlbf_bench_figure *f);

/* mkdir -p: the folder and its parents (existing ones are fine). */
int tlbf_bench_make_dirs(const char *dir, tlbf_error *err);

/* Writes DIR/<name>.json (the load at the end is taken now). */
int tlbf_bench_write(tlbf_bench *b, const char *dir, tlbf_error *err);
/* The same to a named file (its folder must exist). */
int tlbf_bench_write_file(tlbf_bench *b, const char *path, tlbf_error *err);

/* "12345" or "n/a" for a count, "0.812" or "n/a" for a ratio (buf >= 32). */
const char *tlbf_bench_fmt_count(char *buf, double v);
const char *tlbf_bench_fmt_ratio(char *buf, double v);

#ifdef __cplusplus
}
#endif
#endif
