/* test_scenario_limits.c - hostile scenarios and runs (docs/limits.md):
 *  - values outside physical sense (gain 1e300, output interval 1e-9 s,
 *    control rate 1e9 Hz, maximum step 1e-9 s, initial speed 1e6 rad/s,
 *    duration 1e20 s) are rejected with the file, line, key and range;
 *  - unknown keys at every nesting level are errors with file:line and a
 *    "did you mean" suggestion; duplicated keys are errors;
 *  - runs stop at the step, row and wall-time bounds with TLBF_EMAXITER,
 *    keep the rows written so far and name the bound; progress reports obey
 *    their own identities (rate = t / wall, time left = (t_end - t) / rate);
 *  - gravity of 1e308 is reported as gravity, naming the file as given;
 *  - output names from an input never leave the output folder;
 *  - runtime errors name the scenario file (path as given) and the variant.
 * The model is the shipped shoulder (models/shoulder_desapio13.json). */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"

#include "tlbf_control.h"
#include "tlbf_dynamics.h"
#include "tlbf_io.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static char models_dir[4096], model_path[4096];

static int setup(void **state)
{
    (void)state;
    snprintf(models_dir, sizeof models_dir, "%s", tlbf_test_source("models/scenarios"));
    snprintf(model_path, sizeof model_path, "%s",
             tlbf_test_source("models/shoulder_desapio13.json"));
    return 0;
}

/* A scenario on the shoulder, one element per line (so line numbers are
 * known): line 3 holds the initial state (+ initial_extra), line 4 the first
 * task (+ task_extra), line 6 the duration (+ root_extra). */
static void scenario_text(char *buf, size_t size, const char *model, const char *initial_extra,
                          const char *task_extra, const char *root_extra)
{
    snprintf(
        buf, size,
        "{\"scenario\": \"t\", \"model\": \"%s\",\n"
        " \"passive\": [\"sternoclavicular_r2\", \"sternoclavicular_r3\", \"acromioclavicular_r1\","
        " \"acromioclavicular_r2\", \"acromioclavicular_r3\", \"shoulder1_r2\"],\n"
        " \"initial\": {\"q\": {\"elv_angle\": 0.3, \"shoulder_elv\": 0.5, \"elbow_flexion\": "
        "0.5}%s},\n"
        " \"tasks\": [{\"type\": \"coordinates\", \"coordinates\": [\"elv_angle\", "
        "\"shoulder_elv\","
        " \"shoulder_rot\"], \"goal\": [0.8, 1.2, -0.4]%s},\n"
        "   {\"name\": \"hold\", \"type\": \"coordinates\", \"coordinates\": [\"elbow_flexion\","
        " \"pro_sup\", \"deviation\", \"flexion\"], \"goal\": [0.5, 0, 0, 0]}],\n"
        " \"duration\": 0.2%s}\n",
        model, initial_extra, task_extra, root_extra);
}

static int read_text(const char *text, tlbf_scenario *sc, tlbf_error *err)
{
    return tlbf_scenario_read_string(text, "limits_test.json", models_dir, sc, err);
}

static void expect_read_error(const char *initial, const char *task, const char *root, int code,
                              const char *expect1, const char *expect2)
{
    char text[8192];
    scenario_text(text, sizeof text, "../shoulder_desapio13.json", initial, task, root);
    tlbf_scenario sc;
    tlbf_error err = {0};
    int rc = read_text(text, &sc, &err);
    print_message("-> %d: %s\n", rc, err.message);
    assert_int_equal(rc, code);
    assert_non_null(strstr(err.message, expect1));
    if (expect2) assert_non_null(strstr(err.message, expect2));
}

/* A path in the test's folder (eight buffers in turn: a test holds a few at once). */
static const char *tmp_path(const char *name)
{
    static char p[8][4300];
    static int next;
    char *b = p[next++ % 8];
    snprintf(b, sizeof p[0], "%s/%s", tlbf_test_tmpdir(), name);
    return b;
}

static int exists(const char *path)
{
    struct stat sb;
    return stat(path, &sb) == 0;
}

/* Finding 1 and 2: values a run cannot do anything sensible with. Each used
 * to be accepted and then hang (or report "ok" after one row). */
static void test_out_of_range_values(void **state)
{
    (void)state;
    expect_read_error(
        "", ", \"kp\": 1e300", "", TLBF_EINVAL,
        "limits_test.json:4: tasks[0].kp = 1e+300 is outside the accepted range [0, 1e+08]",
        "docs/limits.md");
    expect_read_error(
        "", ", \"kv\": [20, 20, 1e7]", "", TLBF_EINVAL,
        "limits_test.json:4: tasks[0].kv[2] = 1e+07 is outside the accepted range [0, 100000]",
        NULL);
    expect_read_error("", "", ", \"output\": {\"interval\": 1e-9}", TLBF_EINVAL,
                      "limits_test.json:6: output.interval = 1e-09 is outside the accepted range "
                      "[1e-06, 100000] s",
                      NULL);
    expect_read_error("", "", ", \"control\": {\"rate\": 1e9}", TLBF_EINVAL,
                      "limits_test.json:6: control.rate = 1e+09 is outside the accepted range 0 or "
                      "[1e-06, 1e+06] Hz",
                      NULL);
    expect_read_error("", "", ", \"integrator\": {\"max_step\": 1e-9}", TLBF_EINVAL,
                      "limits_test.json:6: integrator.max_step = 1e-09 is outside the accepted "
                      "range 0 or [1e-07, 100000] s",
                      NULL);
    expect_read_error(", \"u\": {\"shoulder_elv\": 1e6}", "", "", TLBF_EINVAL,
                      "limits_test.json:3: initial.u.shoulder_elv = 1e+06 is outside the accepted "
                      "range [-1000, 1000] rad/s",
                      NULL);
    expect_read_error("", "", ",\n \"integrator\": {\"accuracy\": 1e-300}", TLBF_EINVAL,
                      "limits_test.json:7: integrator.accuracy = 1e-300 is outside the accepted "
                      "range [1e-14, 0.5]",
                      NULL);
    /* the duration key is on line 6: 1e20 s used to give one row at t = 0 and "ok" */
    char text[8192];
    scenario_text(text, sizeof text, "../shoulder_desapio13.json", "", "", "");
    char *d = strstr(text, "\"duration\": 0.2");
    assert_non_null(d);
    memcpy(d, "\"duration\": 1e20", 16);
    d[16] = '}';
    d[17] = '\n';
    d[18] = 0;
    tlbf_scenario sc;
    tlbf_error err = {0};
    int rc = read_text(text, &sc, &err);
    print_message("-> %d: %s\n", rc, err.message);
    assert_int_equal(rc, TLBF_EINVAL);
    assert_non_null(strstr(
        err.message,
        "limits_test.json:6: duration = 1e+20 is outside the accepted range [1e-06, 100000] s"));
    /* the same ranges hold for values a program (or a CLI override) sets after reading */
    scenario_text(text, sizeof text, "../shoulder_desapio13.json", "", "", "");
    assert_int_equal(read_text(text, &sc, &err), 0);
    tlbf_scenario_options opt = {NULL, 1, 1e20};
    tlbf_scenario_result res;
    rc = tlbf_scenario_run(&sc, &opt, &res, &err);
    print_message("-> %d: %s\n", rc, err.message);
    assert_int_equal(rc, TLBF_EINVAL);
    assert_non_null(
        strstr(err.message,
               "limits_test.json: duration 1e+20 s is outside the accepted range (0, 100000] s"));
    tlbf_scenario_result_free(&res);
    sc.output_interval = 1e-9;
    opt.duration = 0;
    rc = tlbf_scenario_run(&sc, &opt, &res, &err);
    assert_int_equal(rc, TLBF_EINVAL);
    assert_non_null(strstr(
        err.message, "output interval 1e-09 s is outside the accepted range [1e-06, 100000] s"));
    tlbf_scenario_result_free(&res);
    tlbf_scenario_free(&sc);
}

/* Finding 2: a misspelt key used to be ignored (and the default used). */
static void test_unknown_keys(void **state)
{
    (void)state;
    struct {
        const char *initial, *task, *root, *expect;
    } cases[] = {
        {"", "", ",\n \"durtion\": 0.3",
         "limits_test.json:7: unknown key 'durtion' in the scenario (did you mean 'duration'?)"},
        {"", ",\n \"kpp\": 50", "",
         "limits_test.json:5: unknown key 'kpp' in tasks[0] (did you mean 'kp'?)"},
        {"", ", \"trajectory\": {\"type\": \"min_jerk\",\n \"duraton\": 0.1}", "",
         "limits_test.json:5: unknown key 'duraton' in tasks[0].trajectory (did you mean "
         "'duration'?)"},
        {",\n \"uu\": {}", "", "",
         "limits_test.json:4: unknown key 'uu' in initial (did you mean 'u'?)"},
        {"", "", ", \"integrator\": {\"accuracy\": 1e-8,\n \"max_stp\": 0.01}",
         "limits_test.json:7: unknown key 'max_stp' in integrator (did you mean 'max_step'?)"},
        {"", "", ", \"output\": {\"plot\": false}",
         "limits_test.json:6: unknown key 'plot' in output (did you mean 'plots'?)"},
        {"", "", ", \"limits\": {\"max_step\": 10}",
         "limits_test.json:6: unknown key 'max_step' in limits (did you mean 'max_steps'?)"},
        {"", "", ", \"figure\": {\"titel\": \"x\"}",
         "limits_test.json:6: unknown key 'titel' in figure (did you mean 'title'?)"},
        {"", "", ", \"posture\": {\"kd\": 1}",
         "limits_test.json:6: unknown key 'kd' in posture (did you mean 'kp'?)"},
        {"", "", ", \"divergence\": {\"max_error\": 1}",
         "limits_test.json:6: unknown key 'max_error' in divergence"},
        {"", ", \"body\": \"hand\"", "", "limits_test.json:4: unknown key 'body' in tasks[0]"},
        {"", "", ", \"zzzzzz\": 1",
         "limits_test.json:6: unknown key 'zzzzzz' in the scenario; allowed: scenario,"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i)
        expect_read_error(cases[i].initial, cases[i].task, cases[i].root, TLBF_EINVAL,
                          cases[i].expect, NULL);
    /* no suggestion when nothing is close */
    char text[8192];
    scenario_text(text, sizeof text, "../shoulder_desapio13.json", "", "", ", \"zzzzzz\": 1");
    tlbf_scenario sc;
    tlbf_error err = {0};
    assert_int_equal(read_text(text, &sc, &err), TLBF_EINVAL);
    assert_null(strstr(err.message, "did you mean"));
    /* a key given twice: jansson's position of the second one */
    expect_read_error("", "", ", \"duration\": 0.3", TLBF_EPARSE,
                      "limits_test.json:6:", "duplicate object key");
}

/* A small run of `extra` (limits) written to a file; returns the code. */
static int run_file(const char *name, const char *root_extra, const char *out,
                    const tlbf_run_limits *lim, tlbf_scenario_result *res, tlbf_error *err)
{
    char text[8192];
    scenario_text(text, sizeof text, model_path, "", "", root_extra);
    const char *path = tmp_path(name);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    tlbf_scenario sc;
    memset(res, 0, sizeof *res);
    int rc = tlbf_scenario_read(path, &sc, err);
    if (rc) return rc;
    tlbf_scenario_options opt = {out, 1, 0};
    rc = tlbf_scenario_run_limited(&sc, &opt, lim, res, err);
    tlbf_scenario_free(&sc);
    return rc;
}

/* Rows of an .sto file, counted by tlbf_table_read (an independent reader). */
static int sto_rows(const char *dir, const char *file, double *t_last)
{
    char p[8400];
    snprintf(p, sizeof p, "%s/%s", dir, file);
    tlbf_table t;
    tlbf_error err = {0};
    if (tlbf_table_read(p, &t, &err)) {
        print_message("%s\n", err.message);
        return -1;
    }
    int n = t.n_rows;
    *t_last = n > 0 ? t.time[n - 1] : NAN;
    tlbf_table_free(&t);
    return n;
}

/* Finding 1: the step, row and wall-time bounds stop a run with
 * TLBF_EMAXITER, keep the rows and say which bound and how to raise it. */
static void test_run_bounds(void **state)
{
    (void)state;
    tlbf_scenario_result res;
    tlbf_error err = {0};
    const char *out = tmp_path("steps");
    int rc = run_file("steps.json", ", \"limits\": {\"max_steps\": 30}", out, NULL, &res, &err);
    print_message("-> %d: %s\n", rc, err.message);
    assert_int_equal(rc, TLBF_EMAXITER);
    assert_non_null(strstr(err.message, tmp_path("steps.json"))); /* the file as given */
    assert_non_null(strstr(err.message,
                           "variant 'default': the step limit of 30 integrator steps was reached"));
    assert_non_null(strstr(err.message, "--max-steps N"));
    assert_non_null(strstr(err.message, "\"max_steps\": N"));
    const tlbf_variant_result *v = &res.v[0];
    assert_int_equal(v->status, TLBF_EMAXITER);
    assert_int_equal(v->steps, 30); /* exactly the bound */
    assert_true(v->n_samples >= 2);
    assert_true(v->t_end < 0.2);
    double t_last = 0;
    assert_int_equal(sto_rows(out, "default_q.sto", &t_last), v->n_samples); /* the rows are kept */
    assert_near(t_last, v->t_end, 1e-12);
    tlbf_scenario_result_free(&res);

    /* the caller's bound overrides the scenario's: rows */
    out = tmp_path("rows");
    tlbf_run_limits lim = {0};
    lim.max_rows = 3;
    rc = run_file("rows.json", ", \"limits\": {\"max_rows\": 1000}", out, &lim, &res, &err);
    print_message("-> %d: %s\n", rc, err.message);
    assert_int_equal(rc, TLBF_EMAXITER);
    assert_non_null(strstr(
        err.message,
        "variant 'default': the output row limit of 3 rows was reached at t = 0.03 of 0.2 s"));
    assert_non_null(strstr(err.message, "--max-rows N"));
    assert_int_equal(res.v[0].n_samples, 3);
    assert_int_equal(sto_rows(out, "default_task.sto", &t_last), 3);
    assert_near(t_last, 0.02, 1e-12);
    tlbf_scenario_result_free(&res);

    /* wall time: 1 ms cannot simulate 0.2 s of the shoulder (0.1 s of wall time at least) */
    rc = run_file("wall.json", ", \"limits\": {\"max_wall_seconds\": 0.001}", NULL, NULL, &res,
                  &err);
    print_message("-> %d: %s\n", rc, err.message);
    assert_int_equal(rc, TLBF_EMAXITER);
    assert_non_null(strstr(err.message, "the wall-time limit of 0.001 s was reached"));
    assert_non_null(strstr(err.message, "--max-wall-seconds S"));
    tlbf_scenario_result_free(&res);

    /* the same run without bounds finishes: the defaults are not reached */
    rc = run_file("free.json", "", NULL, NULL, &res, &err);
    assert_int_equal(rc, 0);
    assert_near(res.v[0].t_end, 0.2, 1e-12);
    assert_true(res.v[0].steps < TLBF_DEFAULT_MAX_STEPS / 1000);
    tlbf_scenario_result_free(&res);
}

typedef struct progress_log {
    int calls, bad_order;
    double last_t;
    tlbf_progress last;
    char what[128]; /* p->what lives only during the call */
} progress_log;

static void record(void *user, const tlbf_progress *p)
{
    progress_log *log = user;
    if (p->t < log->last_t) log->bad_order++;
    log->last_t = p->t;
    log->last = *p;
    snprintf(log->what, sizeof log->what, "%s", p->what);
    log->last.what = NULL;
    log->calls++;
}

/* Progress reports: called at the requested interval (here: at every
 * evaluation), with t rising to t_end and the two derived figures obeying
 * rate = t / wall and time left = (t_end - t) / rate. */
static void test_progress(void **state)
{
    (void)state;
    progress_log log = {0, 0, 0, {0}, ""};
    tlbf_run_limits lim = {0};
    lim.progress = record;
    lim.progress_user = &log;
    lim.progress_interval = 1e-12;
    tlbf_scenario_result res;
    tlbf_error err = {0};
    int rc = run_file("progress.json", "", NULL, &lim, &res, &err);
    assert_int_equal(rc, 0);
    print_message("%d reports, last t = %.6g of %.6g s, %.3g s wall, rate %.3g, %.3g s left\n",
                  log.calls, log.last.t, log.last.t_end, log.last.wall_seconds, log.last.rate,
                  log.last.seconds_left);
    assert_true(log.calls >= res.v[0].steps); /* at least one evaluation per step */
    assert_int_equal(log.bad_order, 0);
    assert_string_equal(log.what, "variant 'default'");
    assert_near(log.last.t_end, 0.2, 0);
    assert_true(log.last.t > 0.19 && log.last.t <= 0.2);
    assert_near_rel(log.last.rate * log.last.wall_seconds, log.last.t, 1e-12, 1e-300);
    assert_near_rel(log.last.seconds_left, (log.last.t_end - log.last.t) / log.last.rate, 1e-12,
                    1e-300);
    tlbf_scenario_result_free(&res);
    /* the text the CLI prints */
    tlbf_progress p = {"variant 'x'", 0.5, 2.0, 1.0, 0.5, 3.0};
    char line[256];
    tlbf_progress_format(&p, line, sizeof line);
    assert_string_equal(line,
                        "variant 'x': t = 0.5 of 2 s (25%), 0.5 simulated s per s, about 3 s left");
    p.rate = 0;
    p.seconds_left = INFINITY;
    tlbf_progress_format(&p, line, sizeof line);
    assert_string_equal(
        line, "variant 'x': t = 0.5 of 2 s (25%), 0 simulated s per s, time left unknown");
}

/* The integrator's own bound without any force (tlbf check, tlbf simulate MODEL). */
static void test_integrator_bound(void **state)
{
    (void)state;
    tlbf_model_desc d;
    tlbf_error err = {0};
    assert_int_equal(tlbf_model_read(model_path, NULL, NULL, &d, NULL, &err), 0);
    tlbf_system *sys = NULL;
    tlbf_state *st = NULL;
    tlbf_integrator *it = NULL;
    assert_int_equal(tlbf_system_build(&d, &sys, &err), 0);
    assert_int_equal(tlbf_state_create(sys, &st, &err), 0);
    tlbf_sb_integrator_options io = {1e-8, 0, 0};
    assert_int_equal(tlbf_integrator_create(sys, st, &io, NULL, NULL, &it, &err), 0);
    tlbf_run_limits lim = {0};
    lim.max_steps = 10;
    assert_int_equal(tlbf_integrator_set_limits(it, &lim, "pendulum test", 5.0, &err), 0);
    int rc = tlbf_integrator_step_to(it, 5.0, &err);
    print_message("-> %d: %s\n", rc, err.message);
    assert_int_equal(rc, TLBF_EMAXITER);
    assert_non_null(strstr(
        err.message, "pendulum test: the step limit of 10 integrator steps was reached at t = "));
    long steps = 0, evals = 0;
    tlbf_integrator_stats(it, &steps, &evals);
    assert_int_equal(steps, 10);
    double t = tlbf_state_get_time(sys, st);
    assert_true(t < 5.0);
    tlbf_integrator_free(it);
    tlbf_state_free(st);
    tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
}

/* Finding 2: gravity of 1e308 used to end as "singular mass matrix". */
static void test_gravity(void **state)
{
    (void)state;
    tlbf_model_desc d;
    tlbf_error err = {0};
    assert_int_equal(tlbf_model_read(model_path, NULL, NULL, &d, NULL, &err), 0);
    tlbf_system *sys = NULL;
    const double g_ok[3] = {0, -981, 0}, g_bad[3] = {0, -1e308, 0}, g_big[3] = {600, -900, 0};
    memcpy(d.gravity, g_ok, sizeof g_ok); /* 100 g: accepted */
    assert_int_equal(tlbf_system_build(&d, &sys, &err), 0);
    tlbf_system_free(sys);
    memcpy(d.gravity, g_bad, sizeof g_bad);
    int rc = tlbf_system_build(&d, &sys, &err);
    print_message("-> %d: %s\n", rc, err.message);
    assert_int_equal(rc, TLBF_ENUMERIC);
    assert_non_null(strstr(
        err.message, "gravity (0, -1e+308, 0) m/s^2 has magnitude 1e+308, above the 1000 m/s^2"));
    assert_non_null(strstr(err.message, "shoulder_desapio13.json"));
    memcpy(d.gravity, g_big, sizeof g_big); /* |g| = 1081.67: the norm, not a component */
    rc = tlbf_system_build(&d, &sys, &err);
    assert_int_equal(rc, TLBF_ENUMERIC);
    assert_non_null(strstr(err.message, "magnitude 1081.67"));
    tlbf_model_desc_free(&d);
}

/* Finding 3: output names from an input stay inside the output folder. */
static void test_output_names(void **state)
{
    (void)state;
    struct {
        const char *name, *expect;
    } bad[] = {
        {"", "is empty"},
        {"../../escape_fig", "contains a path separator"},
        {"/tmp/abs", "is an absolute path"},
        {"..", "contains '..'"},
        {"a\tb", "contains a control character"},
        {"a\\b", "contains a path separator"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        tlbf_error err = {0};
        assert_int_equal(tlbf_output_name_check(bad[i].name, "figure.name", &err), TLBF_EINVAL);
        print_message("%s\n", err.message);
        assert_non_null(strstr(err.message, bad[i].expect));
        assert_non_null(strstr(err.message, "figure.name"));
    }
    tlbf_error err = {0};
    assert_int_equal(tlbf_output_name_check("fig7.v2-a_b", "figure.name", &err), 0);
    /* in a scenario file: the reader stops it, with the line */
    expect_read_error(
        "", "", ", \"figure\": {\"name\": \"../../escape_fig\"}", TLBF_EINVAL,
        "limits_test.json:6: figure.name '../../escape_fig' contains a path separator",
        "output names must stay inside the output folder");
    expect_read_error("", "", ", \"variant\": \"../up\"", TLBF_EINVAL,
                      "limits_test.json:6: variant '../up' contains a path separator", NULL);
    /* set after reading (a program, or `--variant`): the run stops it before writing */
    char text[8192];
    scenario_text(text, sizeof text, "../shoulder_desapio13.json", "", "",
                  ", \"figure\": {\"name\": \"ok\"}");
    tlbf_scenario sc;
    assert_int_equal(read_text(text, &sc, &err), 0);
    free(sc.figure_name);
    sc.figure_name = tlbf_strdup("../escape_fig");
    const char *out = tmp_path("names/inside");
    tlbf_scenario_options opt = {out, 0, 0};
    tlbf_scenario_result res;
    int rc = tlbf_scenario_run(&sc, &opt, &res, &err);
    print_message("-> %d: %s\n", rc, err.message);
    assert_int_equal(rc, TLBF_EINVAL);
    assert_non_null(strstr(
        err.message, "limits_test.json: figure.name '../escape_fig' contains a path separator"));
    assert_false(exists(out));
    assert_false(exists(tmp_path("names/escape_fig.svg")));
    tlbf_scenario_result_free(&res);
    tlbf_scenario_free(&sc);
}

/* Finding 4: errors of a scenario name the file as given and the variant. */
static void test_messages(void **state)
{
    (void)state;
    tlbf_scenario_result res;
    tlbf_error err = {0};
    /* at preparation: an unknown coordinate */
    char text[8192];
    scenario_text(text, sizeof text, model_path, "", "", "");
    char *coord = strstr(text, "\"shoulder_rot\"]");
    assert_non_null(coord);
    const char *path = tmp_path("messages_prepare.json");
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "%.*s\"no_such_coordinate\"%s", (int)(coord - text), text,
            coord + strlen("\"shoulder_rot\""));
    fclose(f);
    tlbf_scenario sc;
    assert_int_equal(tlbf_scenario_read(path, &sc, &err), 0);
    tlbf_scenario_options opt = {NULL, 1, 0};
    int rc = tlbf_scenario_run(&sc, &opt, &res, &err);
    print_message("-> %d: %s\n", rc, err.message);
    assert_int_equal(rc, TLBF_EINVAL);
    char expect[8400];
    snprintf(expect, sizeof expect,
             "%s: variant 'default': tasks[0] 'task0': unknown coordinate 'no_such_coordinate'",
             path);
    assert_non_null(strstr(err.message, expect));
    tlbf_scenario_result_free(&res);
    tlbf_scenario_free(&sc);
    /* during the run: a divergence */
    rc = run_file("messages_run.json", ", \"divergence\": {\"max_task_error\": 0.05}", NULL, NULL,
                  &res, &err);
    print_message("-> %d: %s\n", rc, err.message);
    assert_int_equal(rc, TLBF_EDIVERGED);
    snprintf(expect, sizeof expect, "%s: variant 'default': simulation stopped",
             tmp_path("messages_run.json"));
    assert_non_null(strstr(err.message, expect));
    tlbf_scenario_result_free(&res);
}

/* The command line: --max-* options, the check duration, the file as given. */
static void test_cli(void **state)
{
    (void)state;
    const char *exe = tlbf_test_exe();
    char text[8192], cmd[16384];
    scenario_text(text, sizeof text, model_path, "", "", "");
    const char *path = tmp_path("cli.json");
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    const char *out = tmp_path("cli_out");
    snprintf(cmd, sizeof cmd, "'%s' simulate '%s' --out '%s' --no-plots --max-steps 25", exe, path,
             out);
    char *o = NULL;
    int st = tlbf_test_run(cmd, &o);
    print_message("%s\n-> %d\n%s\n", cmd, st, o ? o : "");
    assert_int_equal(st, 1);
    assert_non_null(strstr(o, "tlbf: error: "));
    assert_non_null(strstr(o, "the step limit of 25 integrator steps was reached"));
    assert_non_null(strstr(o, "STOPPED"));
    free(o);
    double t_last = 0;
    int rows = sto_rows(out, "default_q.sto", &t_last);
    assert_true(rows >= 2);
    assert_true(t_last < 0.2);
    /* a model run: rows */
    snprintf(cmd, sizeof cmd, "'%s' simulate '%s' --out '%s' --duration 1 --max-rows 5", exe,
             model_path, tmp_path("model_rows.sto"));
    st = tlbf_test_run(cmd, &o);
    print_message("%s\n-> %d\n%s\n", cmd, st, o ? o : "");
    assert_int_equal(st, 1);
    assert_non_null(strstr(o, "the output row limit of 5 rows was reached"));
    assert_non_null(strstr(o, "--max-rows N"));
    free(o);
    tlbf_table t;
    tlbf_error err = {0};
    assert_int_equal(tlbf_table_read(tmp_path("model_rows.sto"), &t, &err), 0);
    assert_int_equal(t.n_rows, 5);
    assert_near(t.time[4], 0.04, 1e-12);
    tlbf_table_free(&t);
    /* an accuracy no integrator can meet */
    snprintf(cmd, sizeof cmd, "'%s' simulate '%s' --out '%s' --accuracy 1e-300", exe, model_path,
             tmp_path("model_acc.sto"));
    st = tlbf_test_run(cmd, &o);
    assert_int_equal(st, 2);
    assert_non_null(strstr(
        o, "tlbf: error: simulate: --accuracy 1e-300 is outside the accepted range [1e-14, 0.5]"));
    free(o);
    assert_false(exists(tmp_path("model_acc.sto")));
    /* check --duration 1e9 used to run for hours */
    snprintf(cmd, sizeof cmd, "'%s' check '%s' --duration 1e9", exe, model_path);
    st = tlbf_test_run(cmd, &o);
    print_message("%s\n-> %d\n%s\n", cmd, st, o ? o : "");
    assert_int_equal(st, 2);
    assert_non_null(strstr(
        o, "tlbf: error: check: --duration 1e+09 s is outside the accepted range [0, 100000] s"));
    free(o);
    /* check: the step bound of the drift simulation */
    snprintf(cmd, sizeof cmd, "'%s' check '%s' --samples 1 --duration 5 --max-steps 20", exe,
             model_path);
    st = tlbf_test_run(cmd, &o);
    print_message("%s\n-> %d\n%s\n", cmd, st, o ? o : "");
    assert_int_equal(st, 1);
    assert_non_null(
        strstr(o, "check: energy drift simulation: the step limit of 20 integrator steps"));
    free(o);
    /* gravity 1e308 in an .osim model: the gravity is named, with the path as given */
    const char *osim = tlbf_test_source("tests/data/scenarios/huge_gravity.osim");
    const char *cmds[2] = {"check '%s'", "simulate '%s' --out /dev/null"};
    for (int c = 0; c < 2; ++c) {
        char sub[8400];
        snprintf(sub, sizeof sub, cmds[c], osim);
        snprintf(cmd, sizeof cmd, "'%s' %s", exe, sub);
        st = tlbf_test_run(cmd, &o);
        print_message("%s\n-> %d\n%s\n", cmd, st, o ? o : "");
        assert_int_equal(st, 1);
        char expect[8400];
        snprintf(expect, sizeof expect,
                 "tlbf: error: %s: gravity (0, -1e+308, 0) m/s^2 has magnitude 1e+308", osim);
        assert_non_null(strstr(o, expect));
        assert_null(strstr(o, "singular mass matrix"));
        free(o);
    }
    /* an unsafe --variant override */
    snprintf(cmd, sizeof cmd, "'%s' simulate '%s' --out '%s' --variant '../up'", exe, path,
             tmp_path("cli_v"));
    st = tlbf_test_run(cmd, &o);
    print_message("%s\n-> %d\n%s\n", cmd, st, o ? o : "");
    assert_int_equal(st, 1);
    assert_non_null(strstr(o, "variant '../up' contains a path separator"));
    free(o);
    assert_false(exists(tmp_path("cli_v")));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_out_of_range_values),
        cmocka_unit_test(test_unknown_keys),
        cmocka_unit_test(test_run_bounds),
        cmocka_unit_test(test_progress),
        cmocka_unit_test(test_integrator_bound),
        cmocka_unit_test(test_gravity),
        cmocka_unit_test(test_output_names),
        cmocka_unit_test(test_messages),
        cmocka_unit_test(test_cli),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
