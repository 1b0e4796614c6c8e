/* bench_sweep.c - how a posture sweep scales (docs/scaling.md): one run that
 * times the same scenario on 1 and 2 threads (in this process) and on 1 and
 * 2 MPI ranks (`mpirun -n N tlbf posture`, one thread each), and prints the
 * speed-ups and efficiencies, plus what docs/scaling.md's estimate for 64
 * and 1024 ranks is built from: the cost of each unit (mean, spread), the
 * start-up cost of the ranks (mpirun on a finished journal: launch, MPI_Init,
 * reading the scenario, no units) and the bytes a finished unit sends to
 * rank 0. It also checks that all four runs wrote identical files.
 *
 *   bench_sweep [--scenario FILE] [--grid N] [--tlbf PATH] [--out DIR]
 *               [--json FILE] [--quick] [--callgrind]
 *
 * Default scenario models/scenarios/fig11_grid.json with its target grid
 * refined to N points per axis over the same box (--grid, default 4: 64
 * targets x 3 loads = 192 units, enough that neither the ranks' start-up nor
 * the longest unit (about 4% of the work) decides the efficiency; 0 keeps
 * the scenario's own grid); --quick
 * uses fig11.json (4 units) as it is. Callgrind mode counts the instructions
 * of one unit in this process (no threads, no ranks). */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_analysis.h"
#include "tlbf_bench.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>

typedef struct options {
    const char *scenario, *tlbf, *out, *json;
    int quick, callgrind, grid;
} options;

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Times every unit of a one-thread run (the posture ops, wrapped). */
typedef struct timed {
    tlbf_sweep_ops inner;
    double *seconds; /* per unit, wall */
    double *cpu;     /* per unit, the thread's CPU time: what the unit costs on a
                        machine nobody else uses */
} timed;

static double thread_cpu(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int timed_create(void *user, void **w, tlbf_error *err)
{
    timed *t = user;
    return t->inner.worker_create(t->inner.user, w, err);
}

static void timed_free(void *user, void *w)
{
    timed *t = user;
    t->inner.worker_free(t->inner.user, w);
}

static int timed_run(void *user, void *w, long unit, tlbf_sweep_unit *out, tlbf_error *err)
{
    timed *t = user;
    double t0 = now(), c0 = thread_cpu();
    int rc = t->inner.run(t->inner.user, w, unit, out, err);
    t->seconds[unit] = now() - t0;
    if (t->cpu) t->cpu[unit] = thread_cpu() - c0;
    return rc;
}

static int run_threads(const tlbf_posture_scenario *sc, int threads, double *seconds, double *cpu,
                       double *wall, tlbf_sweep_result *res, tlbf_error *err)
{
    timed t = {.seconds = seconds, .cpu = cpu};
    tlbf_posture_sweep_ops(sc, &t.inner);
    tlbf_sweep_ops ops = {&t, timed_create, timed_free, timed_run};
    tlbf_sweep_options so = {.threads = threads};
    double t0 = now();
    int rc = tlbf_sweep_run(tlbf_posture_units(sc), &ops, &so, res, err);
    *wall = now() - t0;
    return rc;
}

/* Wall seconds of `mpirun -n ranks tlbf posture ...` (NAN when it fails);
 * resume 1: from the journal already in dir (the start-up alone when it is
 * complete). */
static double run_ranks(const options *o, int ranks, const char *dir, int resume)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd,
             "mpirun --allow-run-as-root --oversubscribe -n %d %s posture %s --out %s "
             "--threads 1 %s --quiet --no-plot > %s%s.log 2>&1",
             ranks, o->tlbf, o->scenario, dir, resume ? "" : "--restart", dir,
             resume ? "_startup" : "");
    double t0 = now();
    int status = system(cmd);
    double wall = now() - t0;
    if (status != 0) {
        printf("mpirun -n %d failed (exit %d): see %s.log\n", ranks,
               WIFEXITED(status) ? WEXITSTATUS(status) : -1, dir);
        return NAN;
    }
    return wall;
}

/* Rank 0's own cost per unit, without the unit's work: a sweep of units that
 * only fill `values` numbers, kept and journalled as any unit (formatting
 * the line, fflush). What the dealer spends per request besides MPI. */
typedef struct empty_units {
    int values;
} empty_units;

static int empty_create(void *user, void **w, tlbf_error *err)
{
    (void)user;
    (void)err;
    *w = NULL;
    return 0;
}

static void empty_free(void *user, void *w)
{
    (void)user;
    (void)w;
}

static int empty_run(void *user, void *w, long unit, tlbf_sweep_unit *out, tlbf_error *err)
{
    (void)w;
    const empty_units *e = user;
    out->n = e->values;
    out->values = malloc((size_t)e->values * sizeof *out->values);
    if (!out->values) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    for (int k = 0; k < e->values; ++k)
        out->values[k] = sin((double)(unit + k)); /* full-length hexadecimal floats */
    return 0;
}

static double root_cost_per_unit(const char *out_dir, int values, long n, tlbf_error *err)
{
    char journal[4200];
    snprintf(journal, sizeof journal, "%s/empty.journal", out_dir);
    remove(journal);
    empty_units e = {values};
    tlbf_sweep_ops ops = {&e, empty_create, empty_free, empty_run};
    tlbf_sweep_options so = {.threads = 1, .journal = journal, .signature = "empty units"};
    tlbf_sweep_result res;
    double t0 = now();
    int rc = tlbf_sweep_run(n, &ops, &so, &res, err);
    double t = now() - t0;
    tlbf_sweep_result_free(&res);
    remove(journal);
    return rc ? NAN : t / (double)n;
}

static int same_file(const char *a, const char *b)
{
    FILE *fa = fopen(a, "rb"), *fb = fopen(b, "rb");
    int same = fa && fb;
    while (same) {
        int ca = fgetc(fa), cb = fgetc(fb);
        if (ca != cb) same = 0;
        if (ca == EOF || cb == EOF) break;
    }
    if (fa) fclose(fa);
    if (fb) fclose(fb);
    return same;
}

static void add_figure(tlbf_bench *b, const char *name, const char *per, double seconds, long ops,
                       tlbf_error *err)
{
    tlbf_bench_figure f;
    tlbf_bench_figure_init(&f, name, per);
    f.ops = ops;
    f.median_us = f.p95_us = 1e6 * seconds / (double)ops;
    tlbf_bench_add(b, &f, err);
}

static int parse(int argc, char **argv, options *o)
{
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--scenario") && i + 1 < argc)
            o->scenario = argv[++i];
        else if (!strcmp(argv[i], "--tlbf") && i + 1 < argc)
            o->tlbf = argv[++i];
        else if (!strcmp(argv[i], "--out") && i + 1 < argc)
            o->out = argv[++i];
        else if (!strcmp(argv[i], "--json") && i + 1 < argc)
            o->json = argv[++i];
        else if (!strcmp(argv[i], "--grid") && i + 1 < argc)
            o->grid = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--quick"))
            o->quick = 1;
        else if (!strcmp(argv[i], "--callgrind"))
            o->callgrind = 1;
        else {
            printf("usage: bench_sweep [--scenario FILE] [--grid N] [--tlbf PATH] [--out DIR] "
                   "[--json FILE] [--quick] [--callgrind]\n");
            return strcmp(argv[i], "--help") ? 2 : 1;
        }
    }
    return 0;
}

/* One unit under callgrind: its instructions, the per-unit cost of the model. */
static int callgrind_unit(tlbf_bench *b, const tlbf_posture_scenario *sc, tlbf_error *err)
{
    tlbf_sweep_ops ops;
    tlbf_posture_sweep_ops(sc, &ops);
    void *w = NULL;
    int rc = ops.worker_create(ops.user, &w, err);
    if (rc) return rc;
    tlbf_sweep_unit u = {0};
    tlbf_bench_mark m = tlbf_bench_start(b);
    rc = ops.run(ops.user, w, 0, &u, err);
    tlbf_bench_sample s = tlbf_bench_stop(b, &m);
    double ir = tlbf_bench_dump(b, "unit");
    tlbf_bench_figure f;
    tlbf_bench_figure_init(&f, "posture_unit", "work unit");
    f.ops = 1;
    f.median_us = f.p95_us = s.us;
    f.perf_instructions = s.instructions;
    f.callgrind_instructions = ir;
    tlbf_bench_add(b, &f, err);
    printf("one unit: %.0f instructions (callgrind), %.3f s\n", ir, 1e-6 * s.us);
    free(u.values);
    free(u.message);
    ops.worker_free(ops.user, w);
    return rc;
}

static int write_run(const tlbf_posture_scenario *sc, const tlbf_sweep_result *res, const char *dir,
                     tlbf_error *err)
{
    int rc = tlbf_bench_make_dirs(dir, err);
    return rc ? rc : tlbf_posture_write(sc, res, dir, 0, err);
}

static int identical(const char *a, const char *b)
{
    const char *names[2] = {"effort.csv", "summary.json"};
    for (int i = 0; i < 2; ++i) {
        char pa[4200], pb[4200];
        snprintf(pa, sizeof pa, "%s/%s", a, names[i]);
        snprintf(pb, sizeof pb, "%s/%s", b, names[i]);
        if (!same_file(pa, pb)) return 0;
    }
    return 1;
}

/* Wall time of p workers on units of the given costs, in unit order: each
 * worker draws the next unit when it is free (dynamic), or holds every p-th
 * unit (the round-robin deal this engine used before). What the schedule
 * alone costs, whatever the machine's load. */
static double makespan(const double *cost, long n, int p, int dynamic)
{
    double busy[64] = {0};
    for (long i = 0; i < n; ++i) {
        int w = (int)(i % p);
        if (dynamic)
            for (int k = 1; k < p; ++k)
                if (busy[k] < busy[w]) w = k;
        busy[w] += cost[i];
    }
    double m = 0;
    for (int k = 0; k < p; ++k)
        m = fmax(m, busy[k]);
    return m;
}

static void unit_stats(const double *s, long n, double *mean, double *sd, double *max)
{
    double sum = 0, sq = 0;
    *max = 0;
    for (long i = 0; i < n; ++i) {
        sum += s[i];
        *max = fmax(*max, s[i]);
    }
    *mean = sum / (double)n;
    for (long i = 0; i < n; ++i)
        sq += (s[i] - *mean) * (s[i] - *mean);
    *sd = n > 1 ? sqrt(sq / (double)(n - 1)) : 0;
}

static int timing(tlbf_bench *b, const options *o, const tlbf_posture_scenario *sc, tlbf_error *err)
{
    long U = tlbf_posture_units(sc);
    double *s1 = calloc((size_t)U, sizeof *s1), *s2 = calloc((size_t)U, sizeof *s2);
    double *c1 = calloc((size_t)U, sizeof *c1);
    double wall[4] = {NAN, NAN, NAN, NAN};
    tlbf_sweep_result r1, r2;
    int rc = run_threads(sc, 1, s1, c1, &wall[0], &r1, err);
    if (!rc) rc = run_threads(sc, 2, s2, NULL, &wall[1], &r2, err);
    char d[4][4200];
    const char *names[4] = {"threads1", "threads2", "ranks1", "ranks2"};
    for (int k = 0; k < 4; ++k)
        snprintf(d[k], sizeof d[k], "%s/%s", o->out, names[k]);
    if (!rc) rc = write_run(sc, &r1, d[0], err);
    if (!rc) rc = write_run(sc, &r2, d[1], err);
    if (rc) return rc;
    wall[2] = run_ranks(o, 1, d[2], 0);
    wall[3] = run_ranks(o, 2, d[3], 0);
    /* the same commands again on the finished journals: nothing to compute */
    double startup[2] = {run_ranks(o, 1, d[2], 1), run_ranks(o, 2, d[3], 1)};
    int same[4] = {1, identical(d[0], d[1]), identical(d[0], d[2]), identical(d[0], d[3])};
    double mean, sd, max, cmean, csd, cmax;
    unit_stats(s1, U, &mean, &sd, &max);
    unit_stats(c1, U, &cmean, &csd, &cmax);
    int values = tlbf_posture_unit_values(sc);
    long message = 24 + 8L * values; /* sweep_mpi.c: header, then the values */
    printf("scenario %s: %ld units, %d values per unit (%ld bytes sent to rank 0 per unit, "
           "8 bytes back)\n",
           o->scenario, U, values, message);
    printf("unit cost (1 thread): wall mean %.4f s, sd %.4f s, max %.4f s; CPU mean %.4f s, "
           "sd %.4f s, max %.4f s\n",
           mean, sd, max, cmean, csd, cmax);
    double busy = 0;
    for (long i = 0; i < U; ++i)
        busy += c1[i];
    printf("CPU share this process got while running alone on 1 thread: %.0f%% (the rest went "
           "to the machine's other work)\n",
           100 * busy / wall[0]);
    printf("%-22s %10s %9s %11s %10s\n", "run", "wall (s)", "speed-up", "efficiency", "identical");
    for (int k = 0; k < 4; ++k) {
        double base = k < 2 ? wall[0] : wall[2], p = k % 2 ? 2 : 1;
        printf("%-22s %10.3f %9.3f %10.1f%% %10s\n",
               k == 0       ? "1 thread"
                   : k == 1 ? "2 threads"
                   : k == 2 ? "mpirun -n 1"
                            : "mpirun -n 2",
               wall[k], base / wall[k], 100 * base / wall[k] / p, same[k] ? "yes" : "NO");
    }
    double w1 = wall[2] - startup[0], w2 = wall[3] - startup[1];
    printf("rank start-up (the same mpirun on the finished journal, no units): -n 1 %.3f s, "
           "-n 2 %.3f s\n",
           startup[0], startup[1]);
    printf("mpirun -n 2 without the start-up: %.3f s against %.3f s, speed-up %.3f, efficiency "
           "%.1f%%\n",
           w2, w1, w1 / w2, 50 * w1 / w2);
    double total = 0;
    for (long i = 0; i < U; ++i)
        total += c1[i];
    printf("the schedule alone, on the measured CPU cost of each unit (%.3f s in all): 2 workers "
           "drawing units as they free, %.1f%% efficiency; the round-robin deal, %.1f%%\n",
           total, 50 * total / makespan(c1, U, 2, 1), 50 * total / makespan(c1, U, 2, 0));
    double c0 = root_cost_per_unit(o->out, values, 20000, err);
    printf("rank 0's cost per unit besides the unit's work (20000 empty units of %d values, "
           "kept and journalled): %.1f us\n",
           values, 1e6 * c0);
    double load[3] = {NAN, NAN, NAN};
    FILE *la = fopen("/proc/loadavg", "r");
    if (la) {
        if (fscanf(la, "%lf %lf %lf", &load[0], &load[1], &load[2]) != 3) load[0] = NAN;
        fclose(la);
    }
    printf("load average at the end: %.2f %.2f %.2f (the machine is shared)\n", load[0], load[1],
           load[2]);
    json_t *p = tlbf_bench_parameters(b);
    json_object_set_new(p, "scenario", json_string(o->scenario));
    json_object_set_new(p, "units", json_integer(U));
    json_object_set_new(p, "values_per_unit", json_integer(values));
    json_object_set_new(p, "message_bytes_per_unit", json_integer(message));
    json_object_set_new(p, "unit_seconds_mean", json_real(mean));
    json_object_set_new(p, "unit_seconds_sd", json_real(sd));
    json_object_set_new(p, "unit_seconds_max", json_real(max));
    json_object_set_new(p, "unit_cpu_seconds_mean", json_real(cmean));
    json_object_set_new(p, "unit_cpu_seconds_sd", json_real(csd));
    json_object_set_new(p, "unit_cpu_seconds_max", json_real(cmax));
    json_object_set_new(p, "rank_startup_seconds_n1", json_real(startup[0]));
    json_object_set_new(p, "rank_startup_seconds_n2", json_real(startup[1]));
    json_object_set_new(p, "ranks2_efficiency_without_startup", json_real(0.5 * w1 / w2));
    json_object_set_new(p, "load_average_1min_at_end", json_real(load[0]));
    json_object_set_new(p, "root_seconds_per_unit", json_real(c0));
    json_object_set_new(p, "schedule_efficiency_2_dynamic", json_real(0.5 * total / makespan(c1, U, 2, 1)));
    json_object_set_new(p, "schedule_efficiency_2_round_robin",
                        json_real(0.5 * total / makespan(c1, U, 2, 0)));
    json_t *runs = json_object();
    for (int k = 0; k < 4; ++k) {
        json_t *r = json_object();
        double base = k < 2 ? wall[0] : wall[2], q = k % 2 ? 2 : 1;
        json_object_set_new(r, "wall_seconds", json_real(wall[k]));
        json_object_set_new(r, "speedup", json_real(base / wall[k]));
        json_object_set_new(r, "efficiency", json_real(base / wall[k] / q));
        json_object_set_new(r, "identical_to_serial", json_boolean(same[k]));
        json_object_set_new(runs, names[k], r);
    }
    json_object_set_new(p, "runs", runs);
    for (int k = 0; k < 4; ++k)
        add_figure(b, names[k], "work unit", wall[k], U, err);
    tlbf_sweep_result_free(&r1);
    tlbf_sweep_result_free(&r2);
    free(s1);
    free(s2);
    free(c1);
    return same[1] && same[2] && same[3]
        ? 0
        : tlbf_error_set(err, TLBF_ETOLERANCE, "the runs did not write identical files");
}

/* The scenario with its target grid refined to n points per axis over the
 * same box, written to out (the model path made absolute). */
static int refine_grid(const char *scenario, int n, const char *out, tlbf_error *err)
{
    json_error_t je;
    json_t *root = json_load_file(scenario, 0, &je);
    if (!root)
        return tlbf_error_set(err, TLBF_EPARSE, "%s:%d: %s", scenario, je.line, je.text);
    json_t *grid = json_object_get(json_object_get(root, "targets"), "grid");
    const char *model = json_string_value(json_object_get(root, "model"));
    if (!json_is_object(grid) || !model) {
        json_decref(root);
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: --grid needs a scenario with \"model\" and a target \"grid\"",
                              scenario);
    }
    char model_path[8192];
    const char *slash = strrchr(scenario, '/');
    snprintf(model_path, sizeof model_path, "%.*s%s", slash ? (int)(slash - scenario + 1) : 0,
             scenario, model);
    json_object_set_new(root, "model", json_string(model_path));
    const char *axes[3] = {"x", "y", "z"};
    for (int a = 0; a < 3; ++a) {
        json_t *list = json_object_get(grid, axes[a]), *v;
        size_t i;
        double lo = INFINITY, hi = -INFINITY;
        json_array_foreach(list, i, v)
        {
            lo = fmin(lo, json_number_value(v));
            hi = fmax(hi, json_number_value(v));
        }
        if (!(lo < hi)) continue; /* one value: kept */
        json_t *fine = json_array();
        for (int k = 0; k < n; ++k)
            json_array_append_new(fine, json_real(n > 1 ? lo + (hi - lo) * k / (n - 1) : lo));
        json_object_set_new(grid, axes[a], fine);
    }
    int rc = json_dump_file(root, out, JSON_INDENT(2) | JSON_REAL_PRECISION(17))
        ? tlbf_error_set(err, TLBF_EIO, "%s: cannot write", out)
        : 0;
    json_decref(root);
    return rc;
}

int main(int argc, char **argv)
{
    options o = {.grid = 4};
    int prc = parse(argc, argv, &o);
    if (prc) return prc == 1 ? 0 : prc;
    char scen[4096], exe[4096];
    if (!o.scenario) {
        snprintf(scen, sizeof scen, "%s/models/scenarios/%s", TLBF_SOURCE_DIR,
                 o.quick ? "fig11.json" : "fig11_grid.json");
        o.scenario = scen;
    }
    if (!o.tlbf) {
        const char *slash = strrchr(argv[0], '/');
        snprintf(exe, sizeof exe, "%.*s/tlbf", slash ? (int)(slash - argv[0]) : 1,
                 slash ? argv[0] : ".");
        o.tlbf = exe;
    }
    if (!o.out) o.out = "bench-sweep";
    tlbf_error err = {0};
    tlbf_bench b;
    tlbf_bench_mode mode = tlbf_bench_mode_select(o.callgrind, o.quick);
    tlbf_posture_scenario sc;
    int rc = tlbf_bench_open(&b, "bench_sweep", mode, &err);
    if (!rc) rc = tlbf_bench_make_dirs(o.out, &err);
    char refined[4200];
    if (!rc && !o.quick && o.grid > 0 && mode != TLBF_BENCH_CALLGRIND) {
        snprintf(refined, sizeof refined, "%s/grid%d.json", o.out, o.grid);
        rc = refine_grid(o.scenario, o.grid, refined, &err);
        o.scenario = refined;
    }
    if (!rc) rc = tlbf_posture_scenario_read(o.scenario, &sc, NULL, &err);
    if (rc) {
        fprintf(stderr, "bench_sweep: error: %s\n", err.message);
        return 1;
    }
    rc = mode == TLBF_BENCH_CALLGRIND ? callgrind_unit(&b, &sc, &err) : timing(&b, &o, &sc, &err);
    int wrc = o.json ? tlbf_bench_write_file(&b, o.json, &err) : tlbf_bench_write(&b, o.out, &err);
    if (rc || wrc) fprintf(stderr, "bench_sweep: error: %s\n", err.message);
    tlbf_posture_scenario_free(&sc);
    tlbf_bench_close(&b);
    return rc || wrc ? 1 : 0;
}
