/* benchkit.c - timers, instruction counters (perf_event_open and callgrind)
 * and the JSON record shared by every benchmark (docs/benchmarks.md).
 *
 * Hand-written: no Debian library wraps perf_event_open(2) for in-process
 * use (libpfm4 only encodes event names), and reading callgrind's dump
 * header back is a few lines. */
#define _GNU_SOURCE /* syscall(2) */
#include "tlbf_bench.h"

#include <errno.h>
#include <linux/perf_event.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>
#include <valgrind/callgrind.h>

#ifndef TLBF_BUILD_TYPE
#define TLBF_BUILD_TYPE "unknown"
#endif
#ifndef TLBF_SOURCE_DIR
#define TLBF_SOURCE_DIR "."
#endif

const char *tlbf_bench_mode_name(tlbf_bench_mode m)
{
    switch (m) {
    case TLBF_BENCH_QUICK: return "quick";
    case TLBF_BENCH_CALLGRIND: return "callgrind";
    default: return "timing";
    }
}

tlbf_bench_mode tlbf_bench_mode_select(int callgrind_flag, int quick_flag)
{
    const char *env = getenv("TLBF_BENCH_CALLGRIND");
    if (callgrind_flag || (env && !strcmp(env, "1"))) return TLBF_BENCH_CALLGRIND;
    return quick_flag ? TLBF_BENCH_QUICK : TLBF_BENCH_TIMING;
}

static double now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e6 + (double)ts.tv_nsec * 1e-3;
}

/* ------------------------------------------------------------ machine */

static void read_loadavg(double out[3])
{
    out[0] = out[1] = out[2] = NAN;
    FILE *f = fopen("/proc/loadavg", "r");
    if (!f) return;
    if (fscanf(f, "%lf %lf %lf", &out[0], &out[1], &out[2]) != 3) out[0] = out[1] = out[2] = NAN;
    fclose(f);
}

static json_t *number_or_null(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

static json_t *loadavg_json(const double l[3])
{
    json_t *a = json_array();
    for (int i = 0; i < 3; ++i)
        json_array_append_new(a, number_or_null(l[i]));
    return a;
}

static json_t *cpu_model(void)
{
    FILE *f = fopen("/proc/cpuinfo", "r");
    char line[512];
    while (f && fgets(line, sizeof line, f)) {
        if (strncmp(line, "model name", 10)) continue;
        const char *v = strchr(line, ':');
        if (!v) break;
        for (++v; *v == ' ' || *v == '\t'; ++v) {
        }
        line[strcspn(line, "\n")] = '\0';
        fclose(f);
        return json_string(v);
    }
    if (f) fclose(f);
    return json_null();
}

/* first line printed by a git command in the source tree, or "" */
static void git_line(const char *args, char *out, size_t size)
{
    char cmd[2048];
    out[0] = '\0';
    snprintf(cmd, sizeof cmd, "git -C '%s' %s 2>/dev/null", TLBF_SOURCE_DIR, args);
    FILE *p = popen(cmd, "r");
    if (!p) return;
    if (!fgets(out, (int)size, p)) out[0] = '\0';
    out[strcspn(out, "\n")] = '\0';
    pclose(p);
}

static void add_machine(tlbf_bench *b)
{
    json_t *r = b->root;
    char commit[128] = "", dirty[256] = "";
    const char *env = getenv("TLBF_GIT_COMMIT");
    if (env && *env)
        snprintf(commit, sizeof commit, "%s", env);
    else
        git_line("rev-parse HEAD", commit, sizeof commit);
    json_object_set_new(r, "git_commit", *commit ? json_string(commit) : json_null());
    if (!env && *commit) {
        git_line("status --porcelain --untracked-files=no", dirty, sizeof dirty);
        json_object_set_new(r, "git_dirty", json_boolean(*dirty != '\0'));
    }
    json_object_set_new(r, "cpu_model", cpu_model());
    json_object_set_new(r, "cores", json_integer(sysconf(_SC_NPROCESSORS_ONLN)));
    json_object_set_new(r, "load_average_start", loadavg_json(b->load_start));
    json_object_set_new(r, "date", json_string(b->date));
    json_object_set_new(r, "build_type", json_string(TLBF_BUILD_TYPE));
}

/* ------------------------------------------------------------ counters */

static void perf_open(tlbf_bench *b)
{
    b->perf_fd = -1;
    if (b->under_valgrind) {
        snprintf(b->perf_status, sizeof b->perf_status,
                 "not used: running under valgrind (callgrind counts instead)");
        return;
    }
    struct perf_event_attr pe;
    memset(&pe, 0, sizeof pe);
    pe.type = PERF_TYPE_HARDWARE;
    pe.size = sizeof pe;
    pe.config = PERF_COUNT_HW_INSTRUCTIONS;
    pe.disabled = 1;
    pe.exclude_kernel = 1;
    pe.exclude_hv = 1;
    long fd = syscall(SYS_perf_event_open, &pe, 0, -1, -1, 0);
    if (fd < 0) {
        snprintf(b->perf_status, sizeof b->perf_status,
                 "not supported: perf_event_open(instructions, user space) failed: %s%s",
                 strerror(errno),
                 errno == EACCES || errno == EPERM ? " (see /proc/sys/kernel/perf_event_paranoid)"
                                                   : "");
        return;
    }
    /* a counter that opens but never counts (some hypervisors) is no counter */
    uint64_t v = 0;
    ioctl((int)fd, PERF_EVENT_IOC_RESET, 0);
    ioctl((int)fd, PERF_EVENT_IOC_ENABLE, 0);
    volatile double x = 0;
    for (int i = 0; i < 1000; ++i)
        x += i;
    ioctl((int)fd, PERF_EVENT_IOC_DISABLE, 0);
    if (read((int)fd, &v, sizeof v) != (ssize_t)sizeof v || v == 0) {
        close((int)fd);
        snprintf(b->perf_status, sizeof b->perf_status,
                 "not supported: the instructions counter opens but reads nothing");
        return;
    }
    b->perf_fd = (int)fd;
    snprintf(b->perf_status, sizeof b->perf_status, "supported");
}

/* Ir of dump number n, whose trigger must be `region`; NAN otherwise */
static double read_dump(tlbf_bench *b, int n, const char *region)
{
    char path[1200], line[1024], want[256];
    snprintf(path, sizeof path, "%s/callgrind.out.%ld.%d", b->callgrind_dir, (long)getpid(), n);
    snprintf(want, sizeof want, "desc: Trigger: Client Request: %s", region);
    FILE *f = fopen(path, "r");
    if (!f) {
        snprintf(b->callgrind_status, sizeof b->callgrind_status,
                 "dump '%s' not found: run under valgrind --tool=callgrind "
                 "--callgrind-out-file=DIR/callgrind.out.%%p with TLBF_CALLGRIND_DIR=DIR",
                 path);
        return NAN;
    }
    int trigger_ok = 0;
    double ir = NAN;
    while (fgets(line, sizeof line, f)) {
        line[strcspn(line, "\n")] = '\0';
        if (!strcmp(line, want))
            trigger_ok = 1;
        else if (!strncmp(line, "summary:", 8) || !strncmp(line, "totals:", 7)) {
            ir = strtod(strchr(line, ':') + 1, NULL);
            break;
        }
    }
    fclose(f);
    if (!trigger_ok) {
        snprintf(b->callgrind_status, sizeof b->callgrind_status,
                 "dump '%s' is not the one of region '%s'", path, region);
        return NAN;
    }
    return ir;
}

static void callgrind_open(tlbf_bench *b)
{
    const char *dir = getenv("TLBF_CALLGRIND_DIR");
    snprintf(b->callgrind_dir, sizeof b->callgrind_dir, "%s", dir && *dir ? dir : ".");
    if (!b->under_valgrind) {
        snprintf(b->callgrind_status, sizeof b->callgrind_status, "not running under valgrind");
        return;
    }
    snprintf(b->callgrind_status, sizeof b->callgrind_status, "counting");
    /* Regions switch collection on and off; that needs it off outside them.
     * A dump now counts what ran since start: non-zero means the run was
     * started without --collect-atstart=no, so switch collection off. */
    double start = tlbf_bench_dump(b, "tlbf-bench-start");
    if (start > 0) CALLGRIND_TOGGLE_COLLECT;
}

int tlbf_bench_open(tlbf_bench *b, const char *name, tlbf_bench_mode mode, tlbf_error *err)
{
    /* jansson seeds its hash tables at random: parsing a model (JSON) would
     * then cost a different number of instructions on every run */
    json_object_seed(1);
    memset(b, 0, sizeof *b);
    snprintf(b->name, sizeof b->name, "%s", name);
    b->mode = mode;
    b->under_valgrind = RUNNING_ON_VALGRIND ? 1 : 0;
    read_loadavg(b->load_start);
    time_t t = time(NULL);
    struct tm tm;
    gmtime_r(&t, &tm);
    strftime(b->date, sizeof b->date, "%Y-%m-%dT%H:%M:%SZ", &tm);
    b->root = json_object();
    b->figures = json_array();
    if (!b->root || !b->figures) {
        json_decref(b->root);
        json_decref(b->figures);
        b->root = b->figures = NULL;
        return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory for the benchmark record", name);
    }
    json_object_set_new(b->root, "benchmark", json_string(name));
    json_object_set_new(b->root, "schema_version", json_integer(1));
    add_machine(b);
    json_object_set_new(b->root, "mode", json_string(tlbf_bench_mode_name(mode)));
    json_object_set_new(b->root, "under_valgrind", json_boolean(b->under_valgrind));
    json_object_set_new(b->root, "parameters", json_object());
    json_object_set(b->root, "figures", b->figures);
    json_decref(b->figures); /* root holds it */
    perf_open(b);
    callgrind_open(b);
    return 0;
}

void tlbf_bench_close(tlbf_bench *b)
{
    if (!b) return;
    if (b->perf_fd >= 0) close(b->perf_fd);
    json_decref(b->root);
    b->root = b->figures = NULL;
    b->perf_fd = -1;
}

json_t *tlbf_bench_parameters(tlbf_bench *b)
{
    return json_object_get(b->root, "parameters");
}

tlbf_bench_mark tlbf_bench_start(tlbf_bench *b)
{
    tlbf_bench_mark m;
    if (!b) {
        m.t0 = now_us();
        return m;
    }
    if (b->under_valgrind) CALLGRIND_TOGGLE_COLLECT;
    if (b->perf_fd >= 0) {
        ioctl(b->perf_fd, PERF_EVENT_IOC_RESET, 0);
        ioctl(b->perf_fd, PERF_EVENT_IOC_ENABLE, 0);
    }
    m.t0 = now_us();
    return m;
}

tlbf_bench_sample tlbf_bench_stop(tlbf_bench *b, const tlbf_bench_mark *m)
{
    tlbf_bench_sample s;
    s.us = now_us() - m->t0;
    s.instructions = NAN;
    if (!b) return s;
    if (b->perf_fd >= 0) {
        uint64_t v = 0;
        ioctl(b->perf_fd, PERF_EVENT_IOC_DISABLE, 0);
        if (read(b->perf_fd, &v, sizeof v) == (ssize_t)sizeof v) s.instructions = (double)v;
    }
    if (b->under_valgrind) CALLGRIND_TOGGLE_COLLECT;
    return s;
}

double tlbf_bench_dump(tlbf_bench *b, const char *region)
{
    if (!b || !b->under_valgrind) return NAN;
    CALLGRIND_DUMP_STATS_AT(region);
    return read_dump(b, ++b->callgrind_dumps, region);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

double tlbf_bench_quantile(double *v, int n, double q)
{
    if (n <= 0) return NAN;
    qsort(v, (size_t)n, sizeof(double), cmp_double);
    double pos = q * (n - 1);
    int lo = (int)floor(pos);
    int hi = lo + 1 < n ? lo + 1 : lo;
    return v[lo] + (pos - lo) * (v[hi] - v[lo]);
}

/* ------------------------------------------------------------ figures */

void tlbf_bench_figure_init(tlbf_bench_figure *f, const char *name, const char *per)
{
    memset(f, 0, sizeof *f);
    f->name = name;
    f->per = per;
    f->median_us = f->p95_us = f->time_ratio = NAN;
    f->perf_instructions = f->callgrind_instructions = NAN;
    f->perf_ratio = f->callgrind_ratio = NAN;
}

static double jnum(const json_t *o, const char *key)
{
    const json_t *v = json_object_get(o, key);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

int tlbf_bench_find(const tlbf_bench *b, const char *name, tlbf_bench_figure *out)
{
    size_t i;
    json_t *o;
    json_array_foreach(b->figures, i, o)
    {
        const char *n = json_string_value(json_object_get(o, "name"));
        if (!n || strcmp(n, name)) continue;
        tlbf_bench_figure_init(out, n, json_string_value(json_object_get(o, "per")));
        out->ops = (long)json_integer_value(json_object_get(o, "ops"));
        out->median_us = jnum(o, "median_us");
        out->p95_us = jnum(o, "p95_us");
        out->peer = json_string_value(json_object_get(o, "peer"));
        out->time_ratio = jnum(o, "time_ratio");
        out->perf_instructions = jnum(o, "perf_instructions_per_op");
        out->callgrind_instructions = jnum(o, "callgrind_instructions_per_op");
        out->perf_ratio = jnum(o, "perf_instruction_ratio");
        out->callgrind_ratio = jnum(o, "callgrind_instruction_ratio");
        return 1;
    }
    return 0;
}

int tlbf_bench_add(tlbf_bench *b, tlbf_bench_figure *f, tlbf_error *err)
{
    if (!f->name || !f->per)
        return tlbf_error_set(err, TLBF_EINVAL, "%s: a figure needs a name and a unit", b->name);
    tlbf_bench_figure peer;
    if (f->peer && tlbf_bench_find(b, f->peer, &peer)) {
        if (isnan(f->time_ratio)) f->time_ratio = f->median_us / peer.median_us;
        if (isnan(f->perf_ratio)) f->perf_ratio = f->perf_instructions / peer.perf_instructions;
        if (isnan(f->callgrind_ratio))
            f->callgrind_ratio = f->callgrind_instructions / peer.callgrind_instructions;
    }
    json_t *o = json_object();
    if (!o) return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", b->name);
    json_object_set_new(o, "name", json_string(f->name));
    json_object_set_new(o, "per", json_string(f->per));
    json_object_set_new(o, "ops", json_integer(f->ops));
    json_object_set_new(o, "median_us", number_or_null(f->median_us));
    json_object_set_new(o, "p95_us", number_or_null(f->p95_us));
    json_object_set_new(o, "peer", f->peer ? json_string(f->peer) : json_null());
    json_object_set_new(o, "time_ratio", number_or_null(f->time_ratio));
    json_object_set_new(o, "perf_instructions_per_op", number_or_null(f->perf_instructions));
    json_object_set_new(o, "callgrind_instructions_per_op",
                        number_or_null(f->callgrind_instructions));
    json_object_set_new(o, "perf_instruction_ratio", number_or_null(f->perf_ratio));
    json_object_set_new(o, "callgrind_instruction_ratio", number_or_null(f->callgrind_ratio));
    if (json_array_append_new(b->figures, o))
        return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", b->name);
    return 0;
}

int tlbf_bench_series_init(tlbf_bench_series *s, int cap, tlbf_error *err)
{
    memset(s, 0, sizeof *s);
    s->us = calloc((size_t)(cap > 0 ? cap : 1), sizeof(double));
    s->instructions = calloc((size_t)(cap > 0 ? cap : 1), sizeof(double));
    if (!s->us || !s->instructions) {
        tlbf_bench_series_free(s);
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory for %d benchmark samples", cap);
    }
    s->cap = cap > 0 ? cap : 1;
    return 0;
}

void tlbf_bench_series_free(tlbf_bench_series *s)
{
    free(s->us);
    free(s->instructions);
    memset(s, 0, sizeof *s);
}

void tlbf_bench_series_push(tlbf_bench_series *s, const tlbf_bench_sample *x, long ops)
{
    if (s->n >= s->cap || ops <= 0) return;
    s->us[s->n] = x->us / (double)ops;
    s->instructions[s->n] = x->instructions / (double)ops;
    s->ops = ops;
    s->n++;
}

void tlbf_bench_series_callgrind(tlbf_bench_series *s, double instructions, long ops)
{
    if (isnan(instructions) || ops <= 0) return;
    s->callgrind_ir += instructions;
    s->callgrind_ops += ops;
}

void tlbf_bench_series_summary(const tlbf_bench_series *s, tlbf_bench_figure *f)
{
    double *tmp = malloc(sizeof(double) * (size_t)(s->n > 0 ? s->n : 1));
    f->ops = s->ops;
    if (tmp && s->n > 0) {
        memcpy(tmp, s->us, sizeof(double) * (size_t)s->n);
        f->median_us = tlbf_bench_quantile(tmp, s->n, 0.5);
        f->p95_us = tlbf_bench_quantile(tmp, s->n, 0.95);
        int m = 0;
        for (int i = 0; i < s->n; ++i)
            if (isfinite(s->instructions[i])) tmp[m++] = s->instructions[i];
        f->perf_instructions = tlbf_bench_quantile(tmp, m, 0.5);
    }
    free(tmp);
    if (s->callgrind_ops > 0)
        f->callgrind_instructions = s->callgrind_ir / (double)s->callgrind_ops;
}

int tlbf_bench_add_ratio(tlbf_bench *b, const char *name, const char *to, tlbf_error *err)
{
    tlbf_bench_figure f, t;
    if (!tlbf_bench_find(b, name, &f) || !tlbf_bench_find(b, to, &t))
        return tlbf_error_set(err, TLBF_EINVAL, "%s: no figure '%s' or '%s' for a ratio", b->name,
                              name, to);
    size_t i;
    json_t *o;
    json_array_foreach(b->figures, i, o)
    {
        const char *n = json_string_value(json_object_get(o, "name"));
        if (!n || strcmp(n, name)) continue;
        json_t *all = json_object_get(o, "ratios_to");
        if (!all) {
            all = json_object();
            json_object_set_new(o, "ratios_to", all);
        }
        json_t *r = json_object();
        json_object_set_new(r, "time_ratio", number_or_null(f.median_us / t.median_us));
        json_object_set_new(r, "perf_instruction_ratio",
                            number_or_null(f.perf_instructions / t.perf_instructions));
        json_object_set_new(r, "callgrind_instruction_ratio",
                            number_or_null(f.callgrind_instructions / t.callgrind_instructions));
        json_object_set_new(all, to, r);
        break;
    }
    return 0;
}

int tlbf_bench_make_dirs(const char *dir, tlbf_error *err)
{
    char buf[4096];
    snprintf(buf, sizeof buf, "%s", dir);
    for (char *q = buf + 1; *q; ++q)
        if (*q == '/') {
            *q = '\0';
            mkdir(buf, 0777);
            *q = '/';
        }
    if (mkdir(buf, 0777) != 0 && errno != EEXIST)
        return tlbf_error_set(err, TLBF_EIO, "cannot create the output folder '%s': %s", dir,
                              strerror(errno));
    return 0;
}

int tlbf_bench_write_file(tlbf_bench *b, const char *path, tlbf_error *err)
{
    double load_end[3];
    read_loadavg(load_end);
    json_object_set_new(b->root, "load_average_end", loadavg_json(load_end));
    json_object_set_new(b->root, "perf_counters", json_string(b->perf_status));
    json_object_set_new(b->root, "callgrind", json_string(b->callgrind_status));
    if (json_dump_file(b->root, path, JSON_INDENT(2) | JSON_REAL_PRECISION(10)))
        return tlbf_error_set(err, TLBF_EIO, "cannot write '%s': %s", path, strerror(errno));
    return 0;
}

int tlbf_bench_write(tlbf_bench *b, const char *dir, tlbf_error *err)
{
    int rc = tlbf_bench_make_dirs(dir, err);
    if (rc) return rc;
    char path[4096];
    snprintf(path, sizeof path, "%s/%s.json", dir, b->name);
    return tlbf_bench_write_file(b, path, err);
}

const char *tlbf_bench_fmt_count(char *buf, double v)
{
    if (isfinite(v))
        snprintf(buf, 32, "%.0f", v);
    else
        snprintf(buf, 32, "n/a");
    return buf;
}

const char *tlbf_bench_fmt_ratio(char *buf, double v)
{
    if (isfinite(v))
        snprintf(buf, 32, "%.3f", v);
    else
        snprintf(buf, 32, "n/a");
    return buf;
}
