#define _POSIX_C_SOURCE 200809L
/* test_qp_cli.c - `tlbf qpsolve` (answers, JSON keys, bad input) and a small
 * `tlbf qpbench` run whose files and accuracy criteria are checked. */
#include "tlbf_test_util.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static int run(const char *args, char **out)
{
    char cmd[16384];
    snprintf(cmd, sizeof cmd, "%s %s", tlbf_test_exe(), args);
    return tlbf_test_run(cmd, out);
}

static void test_qpsolve_json_answer(void **state)
{
    (void)state;
    /* quadprog's documentation example: x = (2/3, 4/3), objective -74/9 */
    const char *solvers[] = {"sphere", "active-set", "ipopt", "sphere-literal"};
    for (int k = 0; k < 4; ++k) {
        char args[2048], *out = NULL;
        snprintf(args, sizeof args, "qpsolve %s --json --solver %s 2>/dev/null",
                 tlbf_test_source("tests/data/qp/simple.json"), solvers[k]);
        char cmd[8192];
        snprintf(cmd, sizeof cmd, "%s %s", tlbf_test_exe(), args);
        FILE *p = popen(cmd, "r");
        assert_non_null(p);
        json_error_t je;
        json_t *root = json_loadf(p, 0, &je);
        int status = pclose(p);
        assert_non_null(root);
        double tol = k == 2 ? 1e-6 : k == 3 ? 1e-2 : 1e-9;
        if (k < 3) assert_int_equal(status, 0);
        json_t *x = json_object_get(root, "x");
        assert_int_equal(json_array_size(x), 2);
        assert_true(fabs(json_number_value(json_array_get(x, 0)) - 2.0 / 3.0) < tol);
        assert_true(fabs(json_number_value(json_array_get(x, 1)) - 4.0 / 3.0) < tol);
        assert_true(fabs(json_number_value(json_object_get(root, "objective")) + 74.0 / 9.0) < tol);
        assert_non_null(json_object_get(root, "status"));
        assert_non_null(json_object_get(root, "iterations"));
        json_t *kkt = json_object_get(root, "kkt");
        const char *keys[] = {"stationarity", "primal", "dual", "complementarity"};
        for (int i = 0; i < 4; ++i) {
            json_t *v = json_object_get(kkt, keys[i]);
            assert_non_null(v);
            if (k < 3) assert_true(json_number_value(v) < tol);
        }
        if (k < 2)
            assert_string_equal(json_string_value(json_object_get(root, "status")), "optimal");
        json_decref(root);
        free(out);
    }
}

static void expect_error(const char *file, const char *needle)
{
    char args[2048], *out = NULL;
    snprintf(args, sizeof args, "qpsolve %s", tlbf_test_source(file));
    int rc = run(args, &out);
    assert_non_null(out);
    if (rc == 0 || !strstr(out, "tlbf: error:") || !strstr(out, needle))
        print_message("qpsolve %s: exit %d, output:\n%s\n", file, rc, out);
    assert_int_not_equal(rc, 0);
    assert_non_null(strstr(out, "tlbf: error:"));
    assert_non_null(strstr(out, needle));
    free(out);
}

static void test_bad_malformed(void **state)
{
    (void)state;
    expect_error("tests/data/qp/malformed.json", "malformed JSON");
}
static void test_bad_mismatch(void **state)
{
    (void)state;
    expect_error("tests/data/qp/mismatch.json", "mismatched dimensions");
}
static void test_bad_not_pd(void **state)
{
    (void)state;
    expect_error("tests/data/qp/not_pd.json", "not positive definite");
}
static void test_bad_lb_gt_ub(void **state)
{
    (void)state;
    expect_error("tests/data/qp/lb_gt_ub.json", "lb[1] = 2 > ub[1] = 1");
}
static void test_bad_nan(void **state)
{
    (void)state;
    expect_error("tests/data/qp/nan.json", "H[1][1] is NaN");
}
static void test_bad_missing_file(void **state)
{
    (void)state;
    expect_error("tests/data/qp/does_not_exist.json", "cannot open");
}

static void test_infeasible_and_reserves(void **state)
{
    (void)state;
    char args[2048], *out = NULL;
    snprintf(args, sizeof args, "qpsolve %s", tlbf_test_source("tests/data/qp/infeasible.json"));
    int rc = run(args, &out);
    assert_int_not_equal(rc, 0);
    assert_non_null(strstr(out, "infeasible"));
    free(out);
    /* with reserves: a = (1, 1), r = 2 (closed form: the muscles saturate when
     * w is large; r = tau - B^T a) */
    snprintf(args, sizeof args, "qpsolve %s --reserve-weight 100 --json 2>/dev/null",
             tlbf_test_source("tests/data/qp/infeasible.json"));
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "%s %s", tlbf_test_exe(), args);
    FILE *p = popen(cmd, "r");
    json_error_t je;
    json_t *root = json_loadf(p, 0, &je);
    assert_int_equal(pclose(p), 0);
    assert_non_null(root);
    json_t *x = json_object_get(root, "x"), *r = json_object_get(root, "reserves");
    assert_true(fabs(json_number_value(json_array_get(x, 0)) - 1.0) < 1e-9);
    assert_true(fabs(json_number_value(json_array_get(x, 1)) - 1.0) < 1e-9);
    assert_true(fabs(json_number_value(json_array_get(r, 0)) - 2.0) < 1e-9);
    json_decref(root);
}

/* qpsolve --json on a data file: the parsed output (NULL if not JSON) and the
 * exit status */
static json_t *qpsolve_json(const char *file, const char *solver, int *status)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "%s qpsolve %s --json --solver %s 2>/dev/null", tlbf_test_exe(),
             tlbf_test_source(file), solver);
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    json_error_t je;
    json_t *root = json_loadf(p, 0, &je);
    *status = pclose(p);
    return root;
}

static void test_dependent_rows(void **state)
{
    (void)state;
    /* the command: 3 consistent rows for 2 variables (it used to corrupt
     * the heap in the active-set solver) */
    const char *solvers[] = {"sphere", "active-set", "ipopt"};
    for (int k = 0; k < 3; ++k) {
        int status;
        json_t *root = qpsolve_json("tests/data/qp/dependent_rows.json", solvers[k], &status);
        assert_non_null(root);
        assert_int_equal(status, 0);
        assert_string_equal(json_string_value(json_object_get(root, "status")), "optimal");
        json_t *x = json_object_get(root, "x");
        assert_near(json_number_value(json_array_get(x, 0)), 1.0, 1e-9);
        assert_near(json_number_value(json_array_get(x, 1)), 1.0, 1e-9);
        assert_near(json_number_value(json_object_get(root, "objective")), 3.0, 1e-9);
        /* three multipliers, the dropped row's 0; x + f + Aeq^T l = 0 gives
         * l = (-2, -2, 0) */
        json_t *leq = json_object_get(json_object_get(root, "lambda"), "eq");
        assert_int_equal(json_array_size(leq), 3);
        assert_near(json_number_value(json_array_get(leq, 0)), -2.0, 1e-7);
        assert_near(json_number_value(json_array_get(leq, 1)), -2.0, 1e-7);
        assert_near(json_number_value(json_array_get(leq, 2)), 0.0, 0.0);
        /* relative and absolute certificates both there */
        json_t *ka = json_object_get(root, "kkt_absolute");
        assert_non_null(json_object_get(ka, "stationarity"));
        assert_true(json_number_value(json_object_get(json_object_get(root, "kkt"), "primal")) <=
                    1e-8);
        json_decref(root);
    }
    expect_error("tests/data/qp/conflicting_rows.json",
                 "the constraints admit no point (infeasible problem): equality rows conflict: "
                 "row 2 of Aeq is 1 x row 0 + 1 x row 1, but beq[2] = 3 where those rows give 2 "
                 "(off by 1)");
}

static void test_overflowing_objective(void **state)
{
    (void)state;
    /* |f| = 1e308 printed "objective": -nan with status optimal: now refused,
     * naming the entry; and no NaN or Inf in any output */
    expect_error("tests/data/qp/huge_f.json",
                 "huge_f.json: qp: f[0] = -1e+308 is too large (|value| > 1e+100: the objective's "
                 "products would overflow double precision); rescale the problem");
    /* finite entries whose products would overflow */
    expect_error("tests/data/qp/overflow_objective.json", "qp: H[0][0] = 1e+150 is too large");
    char args[2048], *out = NULL;
    snprintf(args, sizeof args, "qpsolve %s --json", tlbf_test_source("tests/data/qp/huge_f.json"));
    assert_int_not_equal(run(args, &out), 0);
    assert_null(strstr(out, "nan"));
    assert_null(strstr(out, "inf"));
    free(out);
}

static double row_num(json_t *row, const char *key)
{
    json_t *v = json_object_get(row, key);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

static void test_qpbench_small(void **state)
{
    (void)state;
    char dir[4096], *out = NULL;
    snprintf(dir, sizeof dir, "%s/qpbench", tlbf_test_tmpdir());
    /* under LeakSanitizer, fontconfig's cache (PNG plots through cairo) is
     * reported at exit: suppress exactly that library for this run */
    char supp[4096];
    snprintf(supp, sizeof supp, "%s", tlbf_test_source("tests/data/qp/lsan_fontconfig.supp"));
    char cmd[16384];
    snprintf(cmd, sizeof cmd,
             "LSAN_OPTIONS=suppressions=%s:print_suppressions=0 %s qpbench --muscles 6,20 "
             "--equalities 1,3 --instances 20 --ipopt-instances 4 --out %s",
             supp, tlbf_test_exe(), dir);
    int rc = tlbf_test_run(cmd, &out);
    if (rc) print_message("%s\n", out ? out : "");
    assert_int_equal(rc, 0);
    free(out);
    const char *files[] = {"qpbench.csv", "qpbench.json", "qpbench.md", "qpbench_instances.csv",
                           "qpbench_time.svg"};
    for (int i = 0; i < 5; ++i) {
        char path[8192];
        struct stat st;
        snprintf(path, sizeof path, "%s/%s", dir, files[i]);
        assert_int_equal(stat(path, &st), 0);
        assert_true(st.st_size > 100);
    }
    char path[8192];
    snprintf(path, sizeof path, "%s/qpbench.json", dir);
    json_error_t je;
    json_t *root = json_load_file(path, 0, &je);
    assert_non_null(root);
    json_t *rows = json_object_get(root, "rows");
    /* 2 x 2 sizes (all have equalities < muscles) x 5 solver configurations */
    assert_int_equal(json_array_size(rows), 20);
    size_t i;
    json_t *row;
    int seen_sphere = 0;
    json_array_foreach(rows, i, row)
    {
        const char *solver = json_string_value(json_object_get(row, "solver"));
        double feasible = row_num(row, "feasible"), infeasible = row_num(row, "infeasible");
        if (!strcmp(solver, "sphere") || !strcmp(solver, "sphere-converged") ||
            !strcmp(solver, "active-set")) {
            /* the accuracy criterion: >= 99% within 1e-9 (here: all of them) */
            assert_true(row_num(row, "success_rate") >= 0.99);
            assert_true(row_num(row, "worst_kkt") <= 1e-9);
            assert_true(row_num(row, "worst_gap") <= 1e-9);
            /* every infeasible instance recognised */
            assert_true(row_num(row, "infeasible_detected") == infeasible);
            assert_true(feasible + infeasible == 20);
            /* ratios measured in the same run */
            assert_true(row_num(row, "ratio_to_reference") > 0);
            assert_true(row_num(row, "ratio_to_ipopt") > 0);
            seen_sphere += !strcmp(solver, "sphere");
        }
        if (!strcmp(solver, "ipopt")) assert_true(row_num(row, "instances") == 4);
    }
    assert_int_equal(seen_sphere, 4);
    json_decref(root);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_qpsolve_json_answer), cmocka_unit_test(test_bad_malformed),
        cmocka_unit_test(test_bad_mismatch),        cmocka_unit_test(test_bad_not_pd),
        cmocka_unit_test(test_bad_lb_gt_ub),        cmocka_unit_test(test_bad_nan),
        cmocka_unit_test(test_bad_missing_file),    cmocka_unit_test(test_infeasible_and_reserves),
        cmocka_unit_test(test_dependent_rows),      cmocka_unit_test(test_overflowing_objective),
        cmocka_unit_test(test_qpbench_small),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
