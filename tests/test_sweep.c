/* test_sweep.c - sweeps on threads and MPI ranks with a journal to resume
 * from (core/analysis/sweep*.c, docs/scaling.md):
 *   - a synthetic sweep whose units' values are known: any thread count
 *     gives them bit for bit, in unit order; a failing unit is kept with its
 *     message and the others go on;
 *   - the journal: a second run resumes every unit and reads back the same
 *     bits; a run cut off mid-line resumes the rest; another signature is
 *     refused with a message naming the journal;
 *   - `tlbf posture` on a grid: --threads 2, a resumed run and `mpirun -n 2`
 *     write effort.csv and summary.json identical to the serial run's. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"
#include "tlbf_analysis.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* ------------------------------------------------- the synthetic sweep */

typedef struct synth {
    int fail_unit; /* this unit fails (-1: none) */
    int workers;   /* created so far */
} synth;

static int synth_create(void *user, void **worker, tlbf_error *err)
{
    (void)err;
    synth *s = user;
    *worker = malloc(sizeof(int));
    *(int *)*worker = s->workers++;
    return 0;
}

static void synth_free(void *user, void *worker)
{
    (void)user;
    free(worker);
}

/* Unit i: i + 1 values, v_k = sin(i) * 10^k + 1 / (k + 1), with numbers
 * whose decimal forms do not round-trip in %.6g (the journal must keep bits). */
static double synth_value(long i, int k)
{
    return sin((double)i) * pow(10.0, k) + 1.0 / (k + 1);
}

static int synth_run(void *user, void *worker, long unit, tlbf_sweep_unit *out, tlbf_error *err)
{
    (void)worker;
    synth *s = user;
    out->n = (int)(unit % 7) + 1;
    out->values = malloc((size_t)out->n * sizeof *out->values);
    for (int k = 0; k < out->n; ++k)
        out->values[k] = synth_value(unit, k);
    if (unit == s->fail_unit)
        return tlbf_error_set(err, TLBF_ENUMERIC, "unit %ld: made to fail\twith a tab", unit);
    return 0;
}

static void check_synth(const tlbf_sweep_result *res, long n, int fail_unit)
{
    assert_int_equal(res->n_units, n);
    for (long i = 0; i < n; ++i) {
        const tlbf_sweep_unit *u = &res->units[i];
        assert_int_equal(u->n, (int)(i % 7) + 1);
        for (int k = 0; k < u->n; ++k) {
            double v = synth_value(i, k);
            assert_memory_equal(&u->values[k], &v, sizeof v);
        }
        if (i == fail_unit) {
            assert_int_equal(u->code, TLBF_ENUMERIC);
            assert_non_null(u->message);
            assert_non_null(strstr(u->message, "made to fail"));
        } else {
            assert_int_equal(u->code, 0);
        }
    }
}

static void run_synth(long n, int threads, const char *journal, const char *signature,
                      int fail_unit, tlbf_sweep_result *res, int expect_rc, tlbf_error *err)
{
    synth s = {.fail_unit = fail_unit};
    tlbf_sweep_ops ops = {&s, synth_create, synth_free, synth_run};
    tlbf_sweep_options so = {.threads = threads, .journal = journal, .signature = signature};
    int rc = tlbf_sweep_run(n, &ops, &so, res, err);
    if (rc != expect_rc)
        fail_msg("sweep returned %d (%s), expected %d", rc, err->message, expect_rc);
    if (!rc) assert_int_equal(s.workers, res->threads);
}

static void test_threads_give_the_same_bits(void **state)
{
    (void)state;
    tlbf_error err = {0};
    for (int threads = 1; threads <= 4; ++threads) {
        tlbf_sweep_result res;
        run_synth(50, threads, NULL, NULL, 17, &res, 0, &err);
        check_synth(&res, 50, 17);
        assert_int_equal(res.failed, 1);
        assert_int_equal(res.computed, 50);
        assert_int_equal(res.threads, threads);
        tlbf_sweep_result_free(&res);
    }
}

static void test_journal_resumes(void **state)
{
    (void)state;
    char journal[4096];
    snprintf(journal, sizeof journal, "%s/sweep.journal", tlbf_test_tmpdir());
    unlink(journal);
    tlbf_error err = {0};
    tlbf_sweep_result res;
    run_synth(30, 2, journal, "synthetic 1", 4, &res, 0, &err);
    check_synth(&res, 30, 4);
    tlbf_sweep_result_free(&res);
    /* everything resumed, the same bits (and the failed unit's message) */
    run_synth(30, 2, journal, "synthetic 1", -1, &res, 0, &err);
    check_synth(&res, 30, 4);
    assert_int_equal(res.resumed, 30);
    assert_int_equal(res.computed, 0);
    tlbf_sweep_result_free(&res);
    /* cut the journal mid-way through a line: the units after the cut and
     * the cut one run again */
    FILE *f = fopen(journal, "r");
    assert_non_null(f);
    char *text = calloc(1 << 20, 1);
    size_t len = fread(text, 1, (1 << 20) - 1, f);
    fclose(f);
    size_t cut = 0;
    for (int lines = 0; cut < len && lines < 11; ++cut)
        lines += text[cut] == '\n';
    cut += 5; /* five characters into the twelfth line: 10 units survive */
    f = fopen(journal, "w");
    fwrite(text, 1, cut, f);
    fclose(f);
    free(text);
    run_synth(30, 3, journal, "synthetic 1", 4, &res, 0, &err);
    check_synth(&res, 30, 4);
    assert_int_equal(res.resumed, 10);
    assert_int_equal(res.computed, 20);
    tlbf_sweep_result_free(&res);
    /* another sweep's journal is refused, naming it */
    run_synth(30, 1, journal, "synthetic 2", -1, &res, TLBF_EINVAL, &err);
    assert_non_null(strstr(err.message, journal));
    assert_non_null(strstr(err.message, "this journal was written by a different sweep"));
    tlbf_sweep_result_free(&res);
}

static void test_progress_format(void **state)
{
    (void)state;
    tlbf_sweep_progress p = {.done = 12, .total = 40, .rate = 3.1, .seconds_left = 28 / 3.1};
    char buf[128];
    tlbf_sweep_progress_format(&p, buf, sizeof buf);
    assert_string_equal(buf, "12/40 units (30%), 3.1 units/s, about 10 s left");
    p.seconds_left = INFINITY;
    p.rate = 0;
    tlbf_sweep_progress_format(&p, buf, sizeof buf);
    assert_string_equal(buf, "12/40 units (30%), 0 units/s, time left not known yet");
}

/* ------------------------------------------------------ tlbf posture */

/* A planar 3-link arm and a grid scenario on it (file name, loads and
 * samples of the family as given): quick units. */
static const char *grid_scenario_sized(const char *name, const char *loads, int samples)
{
    static char path[4096];
    char model[4096];
    const char *dir = tlbf_test_tmpdir();
    snprintf(model, sizeof model, "%s/arm3_grid.json", dir);
    FILE *f = fopen(model, "w");
    assert_non_null(f);
    fprintf(f,
            "{\"format\": \"tlbf-model-1\", \"name\": \"arm3\", \"gravity\": [0, -9.80665, 0],\n"
            " \"bodies\": [\n"
            "  {\"name\": \"l1\", \"mass\": 2, \"mass_center\": [0.15, 0, 0], \"inertia\": [0.001, "
            "0.001, 0.001, 0, 0, 0]},\n"
            "  {\"name\": \"l2\", \"mass\": 1.5, \"mass_center\": [0.12, 0, 0], \"inertia\": "
            "[0.001, 0.001, 0.001, 0, 0, 0]},\n"
            "  {\"name\": \"l3\", \"mass\": 0.5, \"mass_center\": [0.1, 0, 0], \"inertia\": "
            "[0.001, 0.001, 0.001, 0, 0, 0]}],\n"
            " \"coordinates\": [{\"name\": \"q1\", \"range\": [-1.4, 1.4]}, {\"name\": \"q2\", "
            "\"range\": [-1.4, 1.4]}, {\"name\": \"q3\", \"range\": [-1.4, 1.4]}],\n"
            " \"joints\": [\n"
            "  {\"name\": \"j1\", \"type\": \"pin\", \"parent\": \"ground\", \"child\": \"l1\", "
            "\"coordinates\": [\"q1\"]},\n"
            "  {\"name\": \"j2\", \"type\": \"pin\", \"parent\": \"l1\", \"child\": \"l2\", "
            "\"in_parent\": {\"translation\": [0.3, 0, 0]}, \"coordinates\": [\"q2\"]},\n"
            "  {\"name\": \"j3\", \"type\": \"pin\", \"parent\": \"l2\", \"child\": \"l3\", "
            "\"in_parent\": {\"translation\": [0.25, 0, 0]}, \"coordinates\": [\"q3\"]}],\n"
            " \"muscles\": [\n");
    const char *parent[3] = {"ground", "l1", "l2"};
    const double at[3] = {0, 0.3, 0.25}, h[3] = {0.05, 0.04, 0.03}, b[3] = {0.1, 0.08, 0.06};
    for (int i = 0; i < 6; ++i)
        fprintf(f,
                "  %s{\"name\": \"m%d\", \"class\": \"PathActuator\", \"max_isometric_force\": "
                "%d, \"path_points\": [{\"name\": \"o\", \"body\": \"%s\", \"location\": [%g, %g, "
                "0]}, {\"name\": \"i\", \"body\": \"l%d\", \"location\": [%g, 0, 0]}]}\n",
                i ? "," : "", i, 3000 - 1000 * (i % 3), parent[i % 3], at[i % 3],
                i < 3 ? h[i % 3] : -h[i % 3], i % 3 + 1, b[i % 3]);
    fprintf(f, " ]}\n");
    fclose(f);
    snprintf(path, sizeof path, "%s/%s", dir, name);
    f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f,
            "{\"scenario\": \"grid\", \"model\": \"arm3_grid.json\",\n"
            " \"hand\": {\"body\": \"l3\", \"point\": [0.2, 0, 0]},\n"
            " \"initial\": {\"q1\": -0.6, \"q2\": 1.1, \"q3\": 0.9},\n"
            " \"targets\": {\"grid\": {\"x\": [0.45, 0.5], \"y\": [0.1, 0.15], \"z\": [0]}},\n"
            " \"loads_kg\": %s,\n"
            " \"parameter\": {\"type\": \"coordinate\", \"coordinate\": \"q3\", \"range\": "
            "[0.2, 1.3], \"samples\": %d},\n"
            " \"effort\": {\"physiology\": false}, \"search\": {\"resolution\": 1e-7}}\n",
            loads, samples);
    fclose(f);
    return path;
}

static const char *grid_scenario(void)
{
    return grid_scenario_sized("grid.json", "[0, 1.5, 3]", 12);
}

static void same_files(const char *dir_a, const char *dir_b)
{
    const char *const names[2] = {"effort.csv", "summary.json"};
    tlbf_test_assert_same_files(dir_a, dir_b, names, 2);
}

static void run_posture(const char *prefix, const char *scenario, const char *out,
                        const char *extra, char **stdout_text)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "%s%s posture %s --out %s --no-plot %s", prefix, tlbf_test_exe(),
             scenario, out, extra);
    char *output = NULL;
    int status = tlbf_test_run(cmd, &output);
    if (status != 0) fail_msg("%s: exit %d\n%s", cmd, status, output ? output : "");
    if (stdout_text)
        *stdout_text = output;
    else
        free(output);
}

static void test_posture_threads_and_resume_match_serial(void **state)
{
    (void)state;
    const char *sc = grid_scenario(), *dir = tlbf_test_tmpdir();
    char serial[4096], threaded[4096], resumed[4096], journal[4200];
    snprintf(serial, sizeof serial, "%s/serial", dir);
    snprintf(threaded, sizeof threaded, "%s/threads2", dir);
    snprintf(resumed, sizeof resumed, "%s/resumed", dir);
    char *out = NULL;
    run_posture("", sc, serial, "--threads 1 --restart", &out);
    assert_non_null(strstr(out,
                           "summary: 12 units (0 resumed from the journal, 12 computed, 0 "
                           "failed) on 1 rank x 1 thread in"));
    free(out);
    run_posture("", sc, threaded, "--threads 2 --restart", &out);
    assert_non_null(strstr(out, "on 1 rank x 2 threads"));
    free(out);
    same_files(serial, threaded);
    /* a run that stopped after 5 units: its journal cut to the head and 5
     * unit lines (in whatever order they finished), the rest recomputed */
    run_posture("", sc, resumed, "--threads 2 --restart", NULL);
    snprintf(journal, sizeof journal, "%s/sweep.journal", resumed);
    char *text = tlbf_test_slurp(journal);
    char *p = text;
    for (int lines = 0; *p && lines < 6; ++p)
        lines += *p == '\n';
    FILE *f = fopen(journal, "w");
    fwrite(text, 1, (size_t)(p - text), f);
    fclose(f);
    free(text);
    char csv[4200];
    snprintf(csv, sizeof csv, "%s/effort.csv", resumed);
    unlink(csv);
    run_posture("", sc, resumed, "--threads 2", &out);
    assert_non_null(strstr(out,
                           "summary: 12 units (5 resumed from the journal, 7 computed, 0 "
                           "failed)"));
    free(out);
    same_files(serial, resumed);
}

/* Ctrl-C after the first unit of the Fig. 11 sweep: the run says where its
 * units are, the next run resumes from them and writes the files a run that
 * was never stopped writes. */
static void test_posture_interrupted_resumes(void **state)
{
    (void)state;
    const char *dir = tlbf_test_tmpdir();
    char fig11[1024], whole[1024], cut[1024], cmd[16384];
    snprintf(fig11, sizeof fig11, "%s", tlbf_test_source("models/scenarios/fig11.json"));
    snprintf(whole, sizeof whole, "%s/fig11_whole", dir);
    snprintf(cut, sizeof cut, "%s/fig11_cut", dir);
    run_posture("", fig11, whole, "--threads 1 --restart --quiet", NULL);
    snprintf(cmd, sizeof cmd,
             "mkdir -p '%s'; rm -f '%s/sweep.journal'; '%s' posture '%s' --out '%s' --threads 1 "
             "--quiet --no-plot 2> '%s/stderr' & pid=$!; "
             "while [ \"$(cat '%s/sweep.journal' 2>/dev/null | wc -l)\" -lt 2 ]; do "
             "kill -0 $pid 2>/dev/null || break; sleep 0.02; done; "
             "kill -INT $pid; wait $pid; echo \"exit $?\"; cat '%s/stderr'",
             cut, cut, tlbf_test_exe(), fig11, cut, cut, cut, cut);
    char *out = NULL;
    tlbf_test_run(cmd, &out);
    assert_non_null(out);
    print_message("%s", out);
    assert_non_null(strstr(out, "exit 130"));
    assert_non_null(strstr(out,
                           "tlbf: error: posture: the sweep was stopped before the end; the "
                           "units it finished are kept in"));
    free(out);
    run_posture("", fig11, cut, "--threads 1 --quiet", &out);
    assert_null(strstr(out, "(0 resumed"));
    assert_non_null(strstr(out, "summary: 4 units ("));
    free(out);
    same_files(whole, cut);
}

static void test_posture_mpirun_matches_serial(void **state)
{
    (void)state;
    if (!tlbf_sweep_mpi_built()) skip();
    if (tlbf_test_run("command -v mpirun >/dev/null 2>&1", NULL) != 0) skip();
    const char *sc = grid_scenario(), *dir = tlbf_test_tmpdir();
    char serial[4096], ranks[4096];
    snprintf(serial, sizeof serial, "%s/mpi_serial", dir);
    snprintf(ranks, sizeof ranks, "%s/mpi_ranks2", dir);
    run_posture("", sc, serial, "--threads 1 --restart", NULL);
    /* Open MPI refuses root without --allow-run-as-root; its own allocations
     * at exit are not tlbf's leaks */
    char *out = NULL;
    run_posture("ASAN_OPTIONS=detect_leaks=0 mpirun --allow-run-as-root --oversubscribe -n 2 ", sc,
                ranks, "--restart", &out);
    assert_non_null(strstr(out, "on 2 ranks x 1 thread"));
    free(out);
    same_files(serial, ranks);
}

/* Count of lines in a file (0 when absent). */
static int line_count(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) return 0;
    int n = 0, ch;
    while ((ch = fgetc(f)) != EOF)
        n += ch == '\n';
    fclose(f);
    return n;
}

/* An MPI rank killed (SIGKILL) mid-sweep: found by its launcher environment
 * (OMPI_COMM_WORLD_RANK=1) among the processes whose command line names this
 * run's folder (pgrep -f), killed
 * once rank 0 has journalled two units. mpirun ends the job; rank 0 says
 * where the finished units are; the exit status is not 0; the journal keeps
 * what reached rank 0, and a serial run resumed from it writes the files of
 * a serial run that was never stopped. */
static void test_posture_mpi_rank_killed_resumes(void **state)
{
    (void)state;
    if (!tlbf_sweep_mpi_built()) skip();
    if (tlbf_test_run("command -v mpirun >/dev/null 2>&1", NULL) != 0) skip();
    /* 4 targets x 8 loads, 1000 samples each: about 0.05 s of CPU a unit */
    const char *sc =
        grid_scenario_sized("grid_kill.json", "[0, 0.5, 1, 1.5, 2, 2.5, 3, 3.5]", 1000);
    const char *dir = tlbf_test_tmpdir();
    char serial[1024], killed[1024], journal[1100], cmd[16384];
    snprintf(serial, sizeof serial, "%s/kill_serial", dir);
    snprintf(killed, sizeof killed, "%s/kill_ranks2", dir);
    snprintf(journal, sizeof journal, "%s/sweep.journal", killed);
    run_posture("", sc, serial, "--threads 1 --restart --quiet", NULL);
    snprintf(cmd, sizeof cmd,
             "mkdir -p '%s'; rm -f '%s'; "
             "ASAN_OPTIONS=detect_leaks=0 mpirun --allow-run-as-root --oversubscribe -n 2 '%s' "
             "posture '%s' --out '%s' --quiet --no-plot > '%s/stdout' 2> '%s/stderr' & pid=$!; "
             "while [ \"$(cat '%s' 2>/dev/null | wc -l)\" -lt 3 ]; do "
             "kill -0 $pid 2>/dev/null || break; sleep 0.02; done; "
             "victim=; for p in $(pgrep -f -- '%s'); do "
             "if tr '\\0' '\\n' 2>/dev/null < /proc/$p/environ | grep -qx OMPI_COMM_WORLD_RANK=1; "
             "then victim=$p; fi; done; "
             "echo \"victim [$victim]\"; [ -n \"$victim\" ] && kill -9 $victim; "
             "wait $pid; echo \"exit $?\"; cat '%s/stderr'",
             killed, journal, tlbf_test_exe(), sc, killed, dir, dir, journal, killed, dir);
    char *out = NULL;
    tlbf_test_run(cmd, &out);
    assert_non_null(out);
    print_message("%s", out);
    assert_null(strstr(out, "victim []"));
    assert_null(strstr(out, "exit 0\n"));
    assert_non_null(strstr(out, "exit "));
    assert_non_null(strstr(out,
                           "tlbf: error: posture: the sweep was stopped before the end; the "
                           "units it finished are kept in"));
    assert_non_null(strstr(out, journal));
    free(out);
    /* the journal holds the units that reached rank 0: at least the two
     * waited for, and not all 32 (the rank died mid-run) */
    int kept = line_count(journal) - 1;
    print_message("units kept in the journal: %d of 32\n", kept);
    assert_in_range(kept, 2, 31);
    char expect[128];
    snprintf(expect, sizeof expect, "summary: 32 units (%d resumed from the journal, %d computed",
             kept, 32 - kept);
    run_posture("", sc, killed, "--threads 1 --quiet", &out);
    if (!strstr(out, expect)) fail_msg("expected \"%s\" in:\n%s", expect, out);
    free(out);
    same_files(serial, killed);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_threads_give_the_same_bits),
        cmocka_unit_test(test_journal_resumes),
        cmocka_unit_test(test_progress_format),
        cmocka_unit_test(test_posture_threads_and_resume_match_serial),
        cmocka_unit_test(test_posture_interrupted_resumes),
        cmocka_unit_test(test_posture_mpirun_matches_serial),
        cmocka_unit_test(test_posture_mpi_rank_killed_resumes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
