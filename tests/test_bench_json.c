#define _POSIX_C_SOURCE 200809L
/* test_bench_json.c - the benchmark record (docs/benchmarks.md): the JSON of
 * bench_system_queries run in its quick mode has every key, finite positive
 * ratios that are the quotients of the figures they relate, and machine
 * fields read from /proc; the shared kit computes ratios and quantiles
 * right; `tlbf qpbench` refuses sizes that are all not effort QPs. No timing
 * assertions. */
#include "tlbf_bench.h"
#include "tlbf_test_util.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static double num(const json_t *o, const char *key)
{
    const json_t *v = json_object_get(o, key);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

static json_t *find_figure(json_t *figs, const char *name)
{
    size_t i;
    json_t *f;
    json_array_foreach(figs, i, f)
    {
        const char *n = json_string_value(json_object_get(f, "name"));
        if (n && !strcmp(n, name)) return f;
    }
    return NULL;
}

/* the machine and run fields every record carries */
static void check_record_header(json_t *root, const char *benchmark, const char *mode)
{
    assert_string_equal(json_string_value(json_object_get(root, "benchmark")), benchmark);
    assert_int_equal(json_integer_value(json_object_get(root, "schema_version")), 1);
    assert_string_equal(json_string_value(json_object_get(root, "mode")), mode);
    json_t *commit = json_object_get(root, "git_commit");
    assert_true(json_is_null(commit) || strlen(json_string_value(commit)) == 40);
    /* the CPU model as /proc/cpuinfo says it */
    char line[512], model[512] = "";
    FILE *f = fopen("/proc/cpuinfo", "r");
    while (f && fgets(line, sizeof line, f))
        if (!strncmp(line, "model name", 10) && !*model) {
            const char *v = strchr(line, ':') + 1;
            while (*v == ' ' || *v == '\t')
                ++v;
            snprintf(model, sizeof model, "%s", v);
            model[strcspn(model, "\n")] = '\0';
        }
    if (f) fclose(f);
    if (*model) assert_string_equal(json_string_value(json_object_get(root, "cpu_model")), model);
    assert_true(json_integer_value(json_object_get(root, "cores")) >= 1);
    const char *keys[2] = {"load_average_start", "load_average_end"};
    for (int k = 0; k < 2; ++k) {
        json_t *l = json_object_get(root, keys[k]);
        assert_int_equal(json_array_size(l), 3);
        for (size_t i = 0; i < 3; ++i)
            assert_true(json_number_value(json_array_get(l, i)) >= 0);
    }
    const char *date = json_string_value(json_object_get(root, "date"));
    assert_non_null(date);
    int y, mo, d, h, mi, s;
    assert_int_equal(sscanf(date, "%4d-%2d-%2dT%2d:%2d:%2dZ", &y, &mo, &d, &h, &mi, &s), 6);
    assert_true(y >= 2024 && mo >= 1 && mo <= 12);
    assert_non_null(json_string_value(json_object_get(root, "build_type")));
    const char *perf = json_string_value(json_object_get(root, "perf_counters"));
    assert_non_null(perf);
    assert_true(!strcmp(perf, "supported") || !strncmp(perf, "not ", 4));
    assert_string_equal(json_string_value(json_object_get(root, "callgrind")),
                        "not running under valgrind");
    assert_false(json_is_true(json_object_get(root, "under_valgrind")));
}

static void test_system_queries_record(void **state)
{
    (void)state;
    char dir[4096], cmd[8192], path[8192], *out = NULL;
    snprintf(dir, sizeof dir, "%s/bench_json", tlbf_test_tmpdir());
    snprintf(cmd, sizeof cmd, "%s/bench_system_queries --quick --out %s", TLBF_BINARY_DIR, dir);
    int rc = tlbf_test_run(cmd, &out);
    if (rc) print_message("%s\n", out ? out : "");
    assert_int_equal(rc, 0);
    assert_non_null(strstr(out, "ins rat"));
    free(out);
    snprintf(path, sizeof path, "%s/bench_system_queries.json", dir);
    json_error_t je;
    json_t *root = json_load_file(path, 0, &je);
    if (!root) print_message("%s: %s (line %d)\n", path, je.text, je.line);
    assert_non_null(root);
    check_record_header(root, "bench_system_queries", "quick");
    json_t *par = json_object_get(root, "parameters");
    assert_int_equal(json_integer_value(json_object_get(par, "n")), 13);
    assert_int_equal(json_integer_value(json_object_get(par, "nc")), 6);
    const int perf =
        !strcmp(json_string_value(json_object_get(root, "perf_counters")), "supported");
    json_t *figs = json_object_get(root, "figures");
    assert_int_equal(json_array_size(figs), 12);
    const char *ids[6] = {"mass_matrix",         "coriolis",         "gravity",
                          "constraint_jacobian", "forward_dynamics", "station_jacobian"};
    for (int q = 0; q < 6; ++q) {
        char ns[96], nb[96];
        snprintf(ns, sizeof ns, "%s/system", ids[q]);
        snprintf(nb, sizeof nb, "%s/bridge", ids[q]);
        json_t *fs = find_figure(figs, ns), *fb = find_figure(figs, nb);
        assert_non_null(fs);
        assert_non_null(fb);
        const char *keys[] = {"per",
                              "ops",
                              "median_us",
                              "p95_us",
                              "peer",
                              "time_ratio",
                              "perf_instructions_per_op",
                              "callgrind_instructions_per_op",
                              "perf_instruction_ratio",
                              "callgrind_instruction_ratio"};
        for (size_t k = 0; k < sizeof keys / sizeof keys[0]; ++k) {
            assert_non_null(json_object_get(fs, keys[k]));
            assert_non_null(json_object_get(fb, keys[k]));
        }
        assert_string_equal(json_string_value(json_object_get(fs, "per")), "call");
        assert_int_equal(json_integer_value(json_object_get(fs, "ops")), 20);
        assert_string_equal(json_string_value(json_object_get(fs, "peer")), nb);
        assert_true(json_is_null(json_object_get(fb, "peer")));
        double ms = num(fs, "median_us"), mb = num(fb, "median_us"), ratio = num(fs, "time_ratio");
        assert_true(isfinite(ms) && ms > 0 && isfinite(mb) && mb > 0);
        assert_true(num(fs, "p95_us") >= ms);
        /* the ratio is finite, positive and the quotient of the two medians */
        assert_true(isfinite(ratio) && ratio > 0);
        assert_near_rel(ratio, ms / mb, 1e-8, 1e-300);
        assert_true(json_is_null(json_object_get(fs, "callgrind_instructions_per_op")));
        if (perf) {
            double is = num(fs, "perf_instructions_per_op"),
                   ib = num(fb, "perf_instructions_per_op");
            assert_true(is > 0 && ib > 0);
            assert_near_rel(num(fs, "perf_instruction_ratio"), is / ib, 1e-8, 1e-300);
        } else {
            assert_true(json_is_null(json_object_get(fs, "perf_instructions_per_op")));
            assert_true(json_is_null(json_object_get(fs, "perf_instruction_ratio")));
        }
    }
    json_decref(root);
}

/* the kit itself: quantiles, ratios from the peer, NaN written as null */
static void test_kit_figures(void **state)
{
    (void)state;
    double v[5] = {5, 1, 4, 2, 3};
    assert_near(tlbf_bench_quantile(v, 5, 0.5), 3.0, 0);
    assert_near(tlbf_bench_quantile(v, 5, 0.95), 4.8, 1e-12); /* 4 + 0.8 * (5 - 4) */
    assert_true(isnan(tlbf_bench_quantile(v, 0, 0.5)));
    tlbf_bench b;
    tlbf_error err = {0};
    assert_int_equal(tlbf_bench_open(&b, "kit_check", TLBF_BENCH_QUICK, &err), 0);
    tlbf_bench_series s;
    assert_int_equal(tlbf_bench_series_init(&s, 3, &err), 0);
    tlbf_bench_sample x[3] = {{30, NAN}, {10, NAN}, {20, NAN}};
    for (int i = 0; i < 3; ++i)
        tlbf_bench_series_push(&s, &x[i], 10);
    tlbf_bench_series_push(&s, &x[0], 10); /* full: dropped */
    tlbf_bench_series_callgrind(&s, 500.0, 10);
    tlbf_bench_series_callgrind(&s, NAN, 10); /* ignored */
    tlbf_bench_figure peer, f;
    tlbf_bench_figure_init(&peer, "peer", "call");
    tlbf_bench_series_summary(&s, &peer);
    assert_near(peer.median_us, 2.0, 1e-12);
    assert_near(peer.p95_us, 2.9, 1e-12);
    assert_near(peer.callgrind_instructions, 50.0, 0);
    assert_true(isnan(peer.perf_instructions));
    assert_int_equal(tlbf_bench_add(&b, &peer, &err), 0);
    tlbf_bench_figure_init(&f, "other", "call");
    f.median_us = 3.0;
    f.callgrind_instructions = 80.0;
    f.peer = "peer";
    assert_int_equal(tlbf_bench_add(&b, &f, &err), 0);
    assert_near(f.time_ratio, 1.5, 1e-15);
    assert_near(f.callgrind_ratio, 1.6, 1e-15);
    assert_true(isnan(f.perf_ratio));
    assert_int_equal(tlbf_bench_add_ratio(&b, "other", "peer", &err), 0);
    assert_int_equal(tlbf_bench_add_ratio(&b, "other", "missing", &err), TLBF_EINVAL);
    assert_string_equal(err.message, "kit_check: no figure 'other' or 'missing' for a ratio");
    tlbf_bench_figure_init(&f, NULL, "call");
    assert_int_equal(tlbf_bench_add(&b, &f, &err), TLBF_EINVAL);
    assert_string_equal(err.message, "kit_check: a figure needs a name and a unit");
    char dir[4096], path[8192];
    snprintf(dir, sizeof dir, "%s/kit", tlbf_test_tmpdir());
    assert_int_equal(tlbf_bench_write(&b, dir, &err), 0);
    snprintf(path, sizeof path, "%s/kit_check.json", dir);
    json_error_t je;
    json_t *root = json_load_file(path, 0, &je);
    assert_non_null(root);
    json_t *o = find_figure(json_object_get(root, "figures"), "other");
    assert_non_null(o);
    assert_near(num(o, "time_ratio"), 1.5, 1e-12);
    assert_true(json_is_null(json_object_get(o, "perf_instruction_ratio")));
    json_t *r = json_object_get(json_object_get(o, "ratios_to"), "peer");
    assert_near(num(r, "callgrind_instruction_ratio"), 1.6, 1e-12);
    json_decref(root);
    tlbf_bench_series_free(&s);
    tlbf_bench_close(&b);
    /* an unwritable folder: the path as given and the cause */
    tlbf_bench b2;
    assert_int_equal(tlbf_bench_open(&b2, "kit_check", TLBF_BENCH_QUICK, &err), 0);
    assert_int_equal(tlbf_bench_write(&b2, "/proc/no/such/dir", &err), TLBF_EIO);
    assert_non_null(strstr(err.message, "cannot create the output folder '/proc/no/such/dir'"));
    tlbf_bench_close(&b2);
}

static int run_qpbench(const char *args, char **out)
{
    char cmd[16384];
    snprintf(cmd, sizeof cmd, "%s qpbench %s", tlbf_test_exe(), args);
    return tlbf_test_run(cmd, out);
}

/* sizes that are not effort QPs: an error, not an empty table */
static void test_qpbench_rejects_sizes(void **state)
{
    (void)state;
    char args[8192], *out = NULL;
    snprintf(args, sizeof args,
             "--muscles 6 --equalities 7,13 --instances 3 --no-plot --out %s/qp_none",
             tlbf_test_tmpdir());
    int rc = run_qpbench(args, &out);
    assert_non_null(out);
    if (rc == 0) print_message("%s\n", out);
    assert_int_not_equal(rc, 0);
    assert_non_null(strstr(out,
                           "tlbf: error: qpbench: nothing to run: every size has at least as many "
                           "equalities as muscles (fewest equalities 7, most muscles 6); an effort "
                           "QP needs fewer equalities than muscles"));
    assert_null(strstr(out, "median_us"));
    free(out);
    /* equal counts are not effort QPs either */
    snprintf(args, sizeof args,
             "--muscles 6,7 --equalities 7 --instances 3 --no-plot --out %s/qp_none",
             tlbf_test_tmpdir());
    rc = run_qpbench(args, &out);
    assert_int_not_equal(rc, 0);
    assert_non_null(strstr(out, "(fewest equalities 7, most muscles 7)"));
    free(out);
}

/* a mix: the runnable sizes run, the others are skipped */
static void test_qpbench_mixed_sizes(void **state)
{
    (void)state;
    char dir[4096], args[8192], path[8192], *out = NULL;
    snprintf(dir, sizeof dir, "%s/qp_mixed", tlbf_test_tmpdir());
    snprintf(args, sizeof args,
             "--muscles 6,20 --equalities 7 --instances 3 --ipopt-instances 1 "
             "--no-plot --out %s",
             dir);
    int rc = run_qpbench(args, &out);
    if (rc) print_message("%s\n", out ? out : "");
    assert_int_equal(rc, 0);
    assert_non_null(strstr(out, "ins/solve"));
    free(out);
    snprintf(path, sizeof path, "%s/qpbench.json", dir);
    json_error_t je;
    json_t *root = json_load_file(path, 0, &je);
    assert_non_null(root);
    json_t *rows = json_object_get(root, "rows");
    assert_int_equal(json_array_size(rows), 5); /* 20 x 7 only, 5 solver configurations */
    size_t i;
    json_t *row;
    json_array_foreach(rows, i, row)
    {
        assert_int_equal(json_integer_value(json_object_get(row, "muscles")), 20);
        assert_non_null(json_object_get(row, "median_instructions"));
        assert_non_null(json_object_get(row, "instruction_ratio_to_reference"));
        /* not under valgrind: no callgrind count, rather than a zero */
        assert_true(json_is_null(json_object_get(row, "callgrind_instructions")));
        assert_true(json_is_null(json_object_get(row, "callgrind_ratio_to_reference")));
        assert_true(num(row, "ratio_to_reference") > 0);
    }
    json_decref(root);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_system_queries_record),
        cmocka_unit_test(test_kit_figures),
        cmocka_unit_test(test_qpbench_rejects_sizes),
        cmocka_unit_test(test_qpbench_mixed_sizes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
