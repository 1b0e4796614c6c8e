/* test_cli_info_check.c - `tlbf info`, `tlbf check`, `tlbf simulate` and
 * `tlbf demo` run as programs: JSON output parsed with jansson and compared
 * with the model's own numbers (dof = n - m_C, coordinate ranges, the
 * couplings holding in the simulated states file), exit codes for failing
 * checks and bad input. The models: a coupled chain written to a native file
 * here, the shipped models/ files and the OpenSim reference models when
 * present. */
#include "tlbf_test_util.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tlbf_model.h"
#include "tlbf_io.h"

static tlbf_error err;
static char chain_path[4096];

#define OK(call)                                                                                   \
    do {                                                                                           \
        int rc_ = (call);                                                                          \
        if (rc_) fail_msg("%s -> %d: %s", #call, rc_, err.message);                                \
    } while (0)

/* 4 pins, q2 = 0.5 q1 - 0.1 and q3 = 0.3 sin-like spline of q2; q4 free. */
static void write_chain(void)
{
    tlbf_model_desc d;
    OK(tlbf_model_desc_init(&d, "cli_chain", &err));
    d.gravity[1] = -9.81;
    const char *bn[] = {"a", "b", "c", "e"}, *jn[] = {"ja", "jb", "jc", "je"},
               *cn[] = {"q1", "q2", "q3", "q4"};
    int prev = 0;
    for (int k = 0; k < 4; ++k) {
        int b = tlbf_model_add_body(&d, bn[k], &err);
        d.bodies[b].mass = 1.0 + 0.3 * k;
        d.bodies[b].mass_center[1] = -0.15;
        d.bodies[b].inertia[0] = d.bodies[b].inertia[2] = 0.012;
        d.bodies[b].inertia[1] = 0.004;
        int j = tlbf_model_add_joint(&d, jn[k], TLBF_JOINT_PIN, prev, b, &err);
        d.joints[j].in_parent.translation[1] = k ? -0.3 : 0.0;
        d.joints[j].in_parent.rotation_xyz[0] = k == 2 ? 0.6 : 0.0;
        int c = tlbf_model_add_coordinate(&d, cn[k], j, TLBF_MOTION_ROTATIONAL, &err);
        d.coords[c].range[0] = -1.0 - 0.1 * k;
        d.coords[c].range[1] = 1.0 + 0.2 * k;
        d.coords[c].default_value = 0.2 * (k + 1);
        prev = b;
    }
    int c0 = tlbf_model_add_coupling(&d, "q2_of_q1", &err);
    d.couplings[c0].dependent = 1;
    d.couplings[c0].n_independent = 1;
    d.couplings[c0].independent[0] = 0;
    double s = 0.5;
    OK(tlbf_function_make_linear(&d.couplings[c0].function, 1, &s, -0.1, &err));
    int c1 = tlbf_model_add_coupling(&d, "q3_of_q2", &err);
    d.couplings[c1].dependent = 2;
    d.couplings[c1].n_independent = 1;
    d.couplings[c1].independent[0] = 1;
    tlbf_function *f = &d.couplings[c1].function;
    const double kx[] = {-2, -1, 0, 1, 2}, ky[] = {0.2, -0.3, 0.05, 0.3, -0.1};
    f->type = TLBF_FN_NATURAL_CUBIC_SPLINE;
    f->n_args = 1;
    f->n = 5;
    f->x = malloc(sizeof kx);
    f->y = malloc(sizeof ky);
    memcpy(f->x, kx, sizeof kx);
    memcpy(f->y, ky, sizeof ky);
    f->scale = 1.0;
    OK(tlbf_function_prepare(f, &err));
    snprintf(chain_path, sizeof chain_path, "%s/cli_chain.json", tlbf_test_tmpdir());
    OK(tlbf_model_write_json(&d, chain_path, &err));
    tlbf_model_desc_free(&d);
}

static int setup(void **state)
{
    (void)state;
    write_chain();
    return 0;
}


static json_t *parse(const char *text)
{
    json_error_t je;
    json_t *j = json_loads(text ? text : "", 0, &je);
    if (!j) fail_msg("output is not JSON (%s):\n%s", je.text, text ? text : "(null)");
    return j;
}

static double num(json_t *o, const char *key)
{
    json_t *v = json_object_get(o, key);
    if (!json_is_number(v)) fail_msg("key '%s' missing or not a number", key);
    return json_number_value(v);
}

static void test_info_json(void **state)
{
    (void)state;
    char args[4200], *out = NULL;
    snprintf(args, sizeof args, "info '%s' --json", chain_path);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, NULL), 0);
    json_t *j = parse(out);
    assert_string_equal(json_string_value(json_object_get(j, "name")), "cli_chain");
    json_t *coords = json_object_get(j, "coordinates");
    assert_int_equal(json_array_size(coords), 4);
    for (size_t i = 0; i < 4; ++i) {
        json_t *c = json_array_get(coords, i);
        char want[8];
        snprintf(want, sizeof want, "q%zu", i + 1);
        assert_string_equal(json_string_value(json_object_get(c, "name")), want);
        json_t *r = json_object_get(c, "range");
        assert_near(json_number_value(json_array_get(r, 0)), (-1.0 - 0.1 * (double)i), 1e-15);
        assert_near(json_number_value(json_array_get(r, 1)), (1.0 + 0.2 * (double)i), 1e-15);
        assert_near(num(c, "default"), 0.2 * (double)(i + 1), 1e-15);
        assert_true(json_is_false(json_object_get(c, "locked")));
        assert_int_equal(json_is_true(json_object_get(c, "dependent")), i == 1 || i == 2);
    }
    assert_int_equal((int)num(j, "constraints"), 2);
    assert_int_equal((int)num(j, "n"), 4);
    assert_int_equal((int)num(j, "dof"), 2);
    assert_int_equal((int)num(j, "muscles"), 0);
    assert_true(json_is_true(json_object_get(json_object_get(j, "system"), "built")));
    json_decref(j);
    free(out);
    /* text form mentions the dof line */
    snprintf(args, sizeof args, "info '%s'", chain_path);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, NULL), 0);
    assert_non_null(strstr(out, "independent degrees of freedom n - m_C: 2"));
    free(out);
}

static void test_check_json(void **state)
{
    (void)state;
    char args[4200], *out = NULL, *eout = NULL;
    snprintf(args, sizeof args, "check '%s' --json --samples 3 --seed 7", chain_path);
    int rc = tlbf_test_run_tlbf(args, &out, &eout);
    if (rc) fail_msg("exit %d\n%s\n%s", rc, out, eout);
    json_t *j = parse(out);
    double kkt = num(j, "kkt_residual_max"), jac = num(j, "jacobian_fd_error_max"),
           en = num(j, "energy_drift_rel"), cd = num(j, "constraint_drift_max");
    print_message("cli_chain: kkt %.3g jacobian %.3g energy %.3g constraint %.3g\n", kkt, jac, en,
                  cd);
    assert_true(kkt <= 1e-10 && jac <= 1e-6 && en <= 1e-5 && cd <= 1e-8);
    assert_true(kkt > 0 || jac > 0); /* real numbers, not placeholders */
    assert_int_equal((int)num(j, "dof"), 2);
    assert_int_equal((int)num(j, "samples"), 3);
    assert_true(json_is_true(json_object_get(j, "passed")));
    json_decref(j);
    free(out);
    free(eout);
    /* an impossible tolerance: exit 1, the figure named */
    snprintf(args, sizeof args, "check '%s' --json --samples 2 --duration 0.1 --tol-kkt 0",
             chain_path);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &eout), 1);
    j = parse(out);
    assert_true(json_is_false(json_object_get(j, "passed")));
    assert_true(json_is_false(json_object_get(json_object_get(j, "pass"), "kkt_residual_max")));
    assert_non_null(strstr(eout, "kkt_residual_max"));
    json_decref(j);
    free(out);
    free(eout);
}

static void test_simulate(void **state)
{
    (void)state;
    char args[8400], sto[4096], *out = NULL, *eout = NULL;
    snprintf(sto, sizeof sto, "%s/chain.sto", tlbf_test_tmpdir());
    snprintf(args, sizeof args, "simulate '%s' --duration 0.3 --interval 0.01 --out '%s'",
             chain_path, sto);
    int rc = tlbf_test_run_tlbf(args, &out, &eout);
    if (rc) fail_msg("exit %d\n%s\n%s", rc, out, eout);
    free(out);
    free(eout);
    tlbf_table t;
    OK(tlbf_table_read(sto, &t, &err));
    assert_int_equal(t.n_cols, 8);
    assert_int_equal(t.n_rows, 31);
    assert_false(t.in_degrees);
    assert_string_equal(t.labels[0], "/jointset/ja/q1/value");
    assert_string_equal(t.labels[1], "/jointset/ja/q1/speed");
    assert_string_equal(t.labels[6], "/jointset/je/q4/value");
    assert_near(t.time[30], 0.3, 1e-12);
    /* row 0 is the default state; the chain moved under gravity */
    assert_near(t.data[0], 0.2, 1e-15);
    assert_near(t.data[6], 0.8, 1e-15);
    assert_true(fabs(t.data[30 * 8 + 0] - 0.2) > 1e-3);
    /* the coupling q2 = 0.5 q1 - 0.1 and its rate hold in every row */
    for (int r = 0; r < t.n_rows; ++r) {
        const double *row = t.data + (size_t)r * 8;
        assert_near(row[2], (0.5 * row[0] - 0.1), 1e-8);
        assert_near(row[3], 0.5 * row[1], 1e-6);
    }
    tlbf_table_free(&t);
}

static void test_bad_input(void **state)
{
    (void)state;
    char *out = NULL, *eout = NULL;
    const char *cmds[] = {"info", "check", "simulate"};
    for (int k = 0; k < 3; ++k) {
        char args[4400];
        snprintf(args, sizeof args, "%s /nonexistent/no_such_model.json --out /tmp/x.sto", cmds[k]);
        if (k < 2) snprintf(args, sizeof args, "%s /nonexistent/no_such_model.json", cmds[k]);
        int rc = tlbf_test_run_tlbf(args, &out, &eout);
        assert_true(rc != 0);
        assert_non_null(strstr(eout, "no_such_model.json"));
        assert_non_null(strstr(eout, "tlbf: error:"));
        free(out);
        free(eout);
        snprintf(args, sizeof args, "%s '%s' --bogus-option", cmds[k], chain_path);
        assert_int_equal(tlbf_test_run_tlbf(args, &out, &eout), 2);
        assert_non_null(strstr(eout, "--bogus-option"));
        free(out);
        free(eout);
    }
    /* simulate needs --out; check needs numbers */
    char args[4400];
    snprintf(args, sizeof args, "simulate '%s'", chain_path);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &eout), 2);
    assert_non_null(strstr(eout, "--out"));
    free(out);
    free(eout);
    snprintf(args, sizeof args, "check '%s' --samples many", chain_path);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &eout), 2);
    assert_non_null(strstr(eout, "many"));
    free(out);
    free(eout);
    /* help exits 0 */
    assert_int_equal(tlbf_test_run_tlbf("check --help", &out, NULL), 0);
    assert_non_null(strstr(out, "kkt_residual_max"));
    free(out);
}

/* Every shipped model and variant: info's dof equals n - m_C, check passes. */
static void test_shipped_models(void **state)
{
    (void)state;
    char cmd[4600], *out = NULL;
    snprintf(cmd, sizeof cmd, "ls '%s'/models/*.json", TLBF_SOURCE_DIR);
    /* models/ ships its files: their absence is a failure, not a skip */
    if (tlbf_test_run(cmd, &out) != 0 || !out || !strstr(out, ".json"))
        fail_msg("no models/*.json in %s: %s", TLBF_SOURCE_DIR, out ? out : "");
    int models = 0;
    for (char *line = strtok(out, "\n"); line; line = strtok(NULL, "\n")) {
        char **names = NULL;
        int count = 0;
        OK(tlbf_model_json_variants(line, &names, &count, &err));
        for (int k = 0; k < (count ? count : 1); ++k) {
            char args[4600], *o = NULL, *e = NULL;
            snprintf(args, sizeof args, "info '%s' --json%s%s", line, count ? " --variant " : "",
                     count ? names[k] : "");
            assert_int_equal(tlbf_test_run_tlbf(args, &o, &e), 0);
            json_t *j = parse(o);
            int n = (int)num(j, "n"), mc = (int)num(j, "constraints"), dof = (int)num(j, "dof");
            print_message("%s %s: n %d m_C %d dof %d\n", line, count ? names[k] : "", n, mc, dof);
            assert_int_equal(dof, n - mc);
            json_decref(j);
            free(o);
            free(e);
            snprintf(args, sizeof args, "check '%s' --json --samples 2 --duration 0.2%s%s", line,
                     count ? " --variant " : "", count ? names[k] : "");
            int rc = tlbf_test_run_tlbf(args, &o, &e);
            if (rc) fail_msg("check exit %d\n%s\n%s", rc, o, e);
            free(o);
            free(e);
            ++models;
        }
        for (int k = 0; k < count; ++k)
            free(names[k]);
        free(names);
    }
    free(out);
    assert_true(models > 0);
}

/* OpenSim's arm26: 2 dof, 6 muscles, and the self-check passes. */
static void test_reference_arm26(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(arm26, "arm26/arm26.osim");
    char args[4600], *out = NULL, *eout = NULL;
    snprintf(args, sizeof args, "info '%s' --json", arm26);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &eout), 0);
    json_t *j = parse(out);
    assert_int_equal((int)num(j, "dof"), 2);
    assert_int_equal((int)num(j, "constraints"), 0);
    assert_int_equal((int)num(j, "muscles"), 6);
    json_decref(j);
    free(out);
    free(eout);
    snprintf(args, sizeof args, "check '%s' --json --samples 3", arm26);
    int rc = tlbf_test_run_tlbf(args, &out, &eout);
    if (rc) fail_msg("arm26 check exit %d\n%s\n%s", rc, out, eout);
    j = parse(out);
    print_message("arm26: kkt %.3g jacobian %.3g energy %.3g\n", num(j, "kkt_residual_max"),
                  num(j, "jacobian_fd_error_max"), num(j, "energy_drift_rel"));
    json_decref(j);
    free(out);
    free(eout);
}

/* MoBL 2016: 20 coordinates, 13 couplings, dof 7, 47 path actuators; its two
 * sign-flipped inertias are repaired with notes, and the check passes */
static void test_reference_mobl(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(mobl, "mobl2016_ideal_muscles/mobl_2016_ideal_muscles.osim");
    char args[4600], *out = NULL, *eout = NULL;
    snprintf(args, sizeof args, "info '%s' --json", mobl);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &eout), 0);
    json_t *j = parse(out);
    assert_int_equal((int)num(j, "constraints"), 13);
    assert_int_equal((int)num(j, "dof"), 7);
    assert_int_equal((int)num(j, "muscles"), 47);
    assert_int_equal((int)json_array_size(json_object_get(j, "coordinates")), 20);
    assert_non_null(strstr(eout, "body 'clavicle': inertia as written is not physical"));
    json_decref(j);
    free(out);
    free(eout);
    snprintf(args, sizeof args, "check '%s' --json --samples 3 --duration 0.3", mobl);
    int rc = tlbf_test_run_tlbf(args, &out, &eout);
    if (rc) fail_msg("MoBL check exit %d\n%s\n%s", rc, out, eout);
    j = parse(out);
    assert_true(num(j, "kkt_residual_max") <= 1e-10);
    assert_true(num(j, "constraint_drift_max") <= 1e-8);
    print_message("MoBL: kkt %.3g jacobian %.3g energy %.3g constraint %.3g\n",
                  num(j, "kkt_residual_max"), num(j, "jacobian_fd_error_max"),
                  num(j, "energy_drift_rel"), num(j, "constraint_drift_max"));
    json_decref(j);
    free(out);
    free(eout);
}

/* Holzbaur 2005 is purely kinematic: summarized, but its check fails naming
 * a massless body that moves. */
static void test_reference_upper_limb(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(ul, "holzbaur2005_upper_limb/upper_limb.osim");
    char args[4600], *out = NULL, *eout = NULL;
    json_t *j;
    snprintf(args, sizeof args, "info '%s' --json", ul);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &eout), 0);
    j = parse(out);
    int n = (int)num(j, "n"), mc = (int)num(j, "constraints");
    assert_int_equal((int)num(j, "dof"), n - mc);
    assert_true(json_is_false(json_object_get(json_object_get(j, "system"), "built")));
    json_decref(j);
    free(out);
    free(eout);
    snprintf(args, sizeof args, "check '%s'", ul);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &eout), 1);
    assert_non_null(strstr(eout, "has no mass but moves"));
    free(out);
    free(eout);
}

/* `tlbf demo` on a private source tree (TLBF_SOURCE_DIR): a good model passes,
 * a broken one fails the demo (exit 1), an absent reference folder is
 * reported as skipped, the QP step passes; demo_summary.json says so per
 * model and step. */
static void test_demo(void **state)
{
    (void)state;
    char dir[4200], cmd[13000], *out = NULL;
    snprintf(dir, sizeof dir, "%s/demo_src", tlbf_test_tmpdir());
    snprintf(cmd, sizeof cmd, "mkdir -p '%s/models' && cp '%s' '%s/models/chain.json'", dir,
             chain_path, dir);
    assert_int_equal(tlbf_test_run(cmd, NULL), 0);
    snprintf(
        cmd, sizeof cmd,
        "TLBF_SOURCE_DIR='%s' TLBF_REFERENCE_DATA='%s/absent' '%s' demo --samples 2 --out '%s/out'",
        dir, dir, tlbf_test_exe(), dir);
    int rc = tlbf_test_run(cmd, &out);
    if (rc) fail_msg("demo exit %d\n%s", rc, out);
    assert_non_null(strstr(out, "reference models SKIPPED"));
    /* the model passes, the reference folder and the forward step (which
     * needs it) are skipped, and the QP step (independent of the source
     * tree) passes its accuracy criteria */
    assert_non_null(strstr(out, "2 passed, 0 failed, 2 skipped"));
    assert_non_null(strstr(out, "#### step qp"));
    free(out);
    char sum[4300];
    snprintf(sum, sizeof sum, "%s/out/demo_summary.json", dir);
    json_error_t je;
    json_t *j = json_load_file(sum, 0, &je);
    assert_non_null(j);
    json_t *m0 = json_array_get(json_object_get(j, "models"), 0);
    assert_string_equal(json_string_value(json_object_get(m0, "status")), "passed");
    assert_int_equal((int)num(m0, "dof"), 2);
    assert_true(num(json_object_get(m0, "check"), "kkt_residual_max") <= 1e-10);
    json_t *models = json_object_get(j, "models");
    json_t *qp = NULL; /* the qp step's entry; later steps add theirs after it */
    for (size_t k = 0; k < json_array_size(models) && !qp; ++k) {
        const char *step = json_string_value(json_object_get(json_array_get(models, k), "step"));
        if (step && strcmp(step, "qp") == 0) qp = json_array_get(models, k);
    }
    assert_non_null(qp);
    assert_string_equal(json_string_value(json_object_get(qp, "status")), "passed");
    json_decref(j);
    /* a broken shipped model fails the demo, naming the file */
    snprintf(cmd, sizeof cmd, "printf '{ \"bodies\": [' > '%s/models/broken.json'", dir);
    assert_int_equal(tlbf_test_run(cmd, NULL), 0);
    snprintf(
        cmd, sizeof cmd,
        "TLBF_SOURCE_DIR='%s' TLBF_REFERENCE_DATA='%s/absent' '%s' demo --samples 2 --only models",
        dir, dir, tlbf_test_exe());
    assert_int_equal(tlbf_test_run(cmd, &out), 1);
    assert_non_null(strstr(out, "broken.json"));
    assert_non_null(strstr(out, "1 failed"));
    free(out);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_info_json),      cmocka_unit_test(test_check_json),
        cmocka_unit_test(test_simulate),       cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_shipped_models), cmocka_unit_test(test_demo),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_reference_arm26),
        cmocka_unit_test(test_reference_mobl),
        cmocka_unit_test(test_reference_upper_limb),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, setup, NULL);
}
