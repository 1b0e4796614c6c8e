/* test_scenario_muscles.c - muscle-actuated task control (eq. 45) in
 * scenarios (core/control/scenario_muscles.c): on fig7_muscles.json, wherever
 * the QP is feasible the task acceleration that forward dynamics gives under
 * the muscle forces equals f* to 1e-8 and the constraints hold to 1e-9;
 * activations stay in [0, 1]; the written generalized forces equal
 * -L^T f(a) of tlbf_muscle_forces at the written state and activations
 * plus the written actuator torques; activation dynamics follow the exact
 * first-order response between ticks; bad actuation input gives exact
 * codes and messages. */
#include "tlbf_test_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tlbf_control.h"
#include "tlbf_dynamics.h"
#include "tlbf_io.h"
#include "tlbf_muscle.h"

#define OK(call)                                                                                   \
    do {                                                                                           \
        int rc_ = (call);                                                                          \
        if (rc_) fail_msg("%s -> %d: %s", #call, rc_, err.message);                                \
    } while (0)

static tlbf_error err;

#ifdef TLBF_SANITIZED
#define RUN_SECONDS 0.06 /* sanitizer runs look for memory errors; the release run goes longer */
#else
#define RUN_SECONDS 0.3
#endif

static void read_table(const char *dir, const char *variant, const char *what, tlbf_table *t)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s_%s.sto", dir, variant, what);
    OK(tlbf_table_read(path, t, &err));
}

/* tau of the _tau file against -L^T f(a) + the actuators at the written
 * state: the run's generalized force is the muscles' own (rigid tendon). */
static void check_written_forces(const tlbf_scenario *sc, const char *dir, const char *variant)
{
    tlbf_model_desc d;
    tlbf_system *sys;
    tlbf_state *st;
    tlbf_muscle_set *set;
    OK(tlbf_model_read(sc->model, variant, NULL, &d, NULL, &err));
    OK(tlbf_system_build(&d, &sys, &err));
    OK(tlbf_state_create(sys, &st, &err));
    OK(tlbf_muscle_set_create(sys, TLBF_PATHS_ANALYTIC, &set, &err));
    tlbf_table tq, tu, ta, tt, tp;
    read_table(dir, variant, "q", &tq);
    read_table(dir, variant, "u", &tu);
    read_table(dir, variant, "activations", &ta);
    read_table(dir, variant, "tau", &tt);
    read_table(dir, variant, "qp", &tp);
    int n = tlbf_system_n(sys), r = tlbf_muscle_set_count(set);
    assert_int_equal(ta.n_cols, r);
    assert_int_equal(tt.n_cols, n);
    double q[64], u[64], tau[64];
    double worst = 0;
    for (int row = 0; row < tq.n_rows; row += 3) {
        for (int i = 0; i < n; ++i) {
            int c = tlbf_table_find(&tq, tlbf_system_coordinate_name(sys, i));
            assert_true(c >= 0);
            q[i] = tq.data[(size_t)row * tq.n_cols + c];
            u[i] = tu.data[(size_t)row * tu.n_cols + c];
        }
        OK(tlbf_state_set_q(sys, st, q, &err));
        OK(tlbf_state_set_u(sys, st, u, &err));
        OK(tlbf_muscle_forces(set, st, ta.data + (size_t)row * r, TLBF_TENDON_RIGID, NULL, tau,
                              &err));
        for (int c = 0; c < tp.n_cols; ++c) { /* <coordinate>_torque / _reserve columns */
            const char *l = tp.labels[c];
            const char *us = strrchr(l, '_');
            if (!us || (strcmp(us, "_torque") && strcmp(us, "_reserve"))) continue;
            char name[128];
            snprintf(name, sizeof name, "%.*s", (int)(us - l), l);
            int j = tlbf_system_find_coordinate(sys, name);
            assert_true(j >= 0);
            tau[j] += tp.data[(size_t)row * tp.n_cols + c];
        }
        for (int j = 0; j < n; ++j) {
            double e = tt.data[(size_t)row * n + j];
            worst = fmax(worst, fabs(tau[j] - e) / fmax(1.0, fabs(e)));
        }
    }
    print_message("%s: written tau against -L^T f(a) + actuators: worst relative %.3g\n", variant,
                  worst);
    assert_below(worst, 1e-9);
    tlbf_table_free(&tq);
    tlbf_table_free(&tu);
    tlbf_table_free(&ta);
    tlbf_table_free(&tt);
    tlbf_table_free(&tp);
    tlbf_muscle_set_free(set);
    tlbf_state_free(st);
    tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
}

/* fig7_muscles on both shoulders: the law (45) met where the QP is
 * feasible. */
static void test_fig7_muscles(void **state)
{
    (void)state;
    tlbf_scenario sc;
    OK(tlbf_scenario_read(tlbf_test_source("models/scenarios/fig7_muscles.json"), &sc, &err));
    assert_int_equal(sc.muscles, 1);
    const char *dir = tlbf_test_tmpdir();
    tlbf_scenario_options so = {dir, 1, RUN_SECONDS};
    tlbf_scenario_result res;
    OK(tlbf_scenario_run(&sc, &so, &res, &err));
    assert_int_equal(res.n_variants, 2);
    for (int v = 0; v < 2; ++v) {
        const tlbf_variant_result *vr = &res.v[v];
        print_message("%s: %ld QPs, muscles short at %ld (by up to %.3g N m; reserves %ld, "
                      "unmet %ld), feasible samples %ld of %d, max task accel error %.3g, "
                      "max |phi| %.3g, activations [%.3g, %.3g]\n",
                      vr->variant, vr->qp_solves, vr->qp_infeasible, vr->max_infeasible_residual,
                      vr->qp_reserve_used, vr->qp_unmet, vr->feasible_samples, vr->n_samples,
                      vr->max_task_accel_error_feasible, vr->max_constraint_error_feasible,
                      vr->min_activation, vr->max_activation);
        assert_int_equal(vr->status, 0);
        assert_int_equal(vr->n_muscles, 20);
        assert_true(vr->feasible_samples >= vr->n_samples / 2);
        assert_below(vr->max_task_accel_error_feasible, 1e-8);
        assert_below(vr->max_constraint_error_feasible, 1e-9);
        assert_true(vr->min_activation >= 0.0);
        assert_true(vr->max_activation <= 1.0);
        /* the task follows the closed-form error response of f* */
        assert_below(vr->max_closed_form_error, 1e-6);
        check_written_forces(&sc, dir, vr->variant);
    }
    tlbf_scenario_result_free(&res);
    tlbf_scenario_free(&sc);
}

/* With a control rate and activation dynamics, between two ticks (one
 * output sample each) the applied activation follows the exact response to
 * the command held over the interval: a1 = c0 + (a0 - c0) exp(-h / tau). */
static void test_activation_dynamics(void **state)
{
    (void)state;
    tlbf_scenario sc;
    OK(tlbf_scenario_read(tlbf_test_source("models/scenarios/fig7_muscles.json"), &sc, &err));
    sc.control_rate = 200;
    sc.output_interval = 1.0 / 200;
    sc.activation_time_constant = 0.015;
    free(sc.variants[0]);
    free(sc.variants[1]);
    sc.variants[0] = tlbf_strdup("simple");
    sc.n_variants = 1;
    const char *dir = tlbf_test_tmpdir();
    tlbf_scenario_options so = {dir, 1, 0.05};
    tlbf_scenario_result res;
    OK(tlbf_scenario_run(&sc, &so, &res, &err));
    tlbf_table ta;
    read_table(dir, "simple", "activations", &ta);
    int r = ta.n_cols / 2;
    assert_int_equal(r, 20);
    double decay = exp(-(1.0 / 200) / 0.015), worst = 0, moved = 0;
    for (int k = 0; k + 1 < ta.n_rows; ++k)
        for (int i = 0; i < r; ++i) {
            double a0 = ta.data[(size_t)k * ta.n_cols + i];
            double c0 = ta.data[(size_t)k * ta.n_cols + r + i];
            double a1 = ta.data[(size_t)(k + 1) * ta.n_cols + i];
            worst = fmax(worst, fabs(a1 - (c0 + (a0 - c0) * decay)));
            moved = fmax(moved, fabs(a1 - a0));
            assert_true(a0 >= 0 && a0 <= 1);
        }
    print_message("activation dynamics: worst deviation from the first-order response %.3g "
                  "(largest change per tick %.3g)\n",
                  worst, moved);
    assert_below(worst, 1e-12);
    assert_true(moved > 1e-3); /* the activations did move */
    tlbf_table_free(&ta);
    tlbf_scenario_result_free(&res);
    tlbf_scenario_free(&sc);
}

static int read_error(const char *actuation, char *msg, size_t size)
{
    char text[2048];
    snprintf(text, sizeof text,
             "{\"scenario\": \"bad\", \"model\": \"shoulder_desapio13.json\",\n"
             " \"tasks\": [{\"name\": \"t\", \"type\": \"coordinates\",\n"
             "   \"coordinates\": [\"shoulder_elv\"], \"goal\": [1.0]}],\n"
             " \"actuation\": %s}",
             actuation);
    tlbf_scenario sc;
    int rc = tlbf_scenario_read_string(text, "bad.json", tlbf_test_source("models"), &sc, &err);
    snprintf(msg, size, "%s", err.message);
    if (!rc) tlbf_scenario_free(&sc);
    return rc;
}

/* Bad actuation input: exact codes and messages (file, line, key). */
static void test_bad_actuation(void **state)
{
    (void)state;
    char msg[1024];
    assert_int_equal(read_error("\"springs\"", msg, sizeof msg), TLBF_EINVAL);
    assert_string_equal(msg,
                        "bad.json:4: actuation must be \"torques\" (ideal joint torques) or "
                        "\"muscles\" (the model's muscles)");
    assert_int_equal(
        read_error("{\"type\": \"muscles\", \"solver\": \"simplex\"}", msg, sizeof msg),
        TLBF_EINVAL);
    assert_string_equal(msg,
                        "bad.json:4: actuation.solver: unknown QP solver 'simplex' (use "
                        "sphere, sphere-literal, ipopt or active-set)");
    assert_int_equal(read_error("{\"type\": \"muscles\", \"reserve\": {}}", msg, sizeof msg),
                     TLBF_EINVAL);
    assert_non_null(strstr(msg, "unknown key 'reserve' in actuation (did you mean 'reserves'?)"));
    /* activation dynamics without a control rate: found when the run is prepared */
    tlbf_scenario sc;
    OK(tlbf_scenario_read(tlbf_test_source("models/scenarios/fig7_muscles.json"), &sc, &err));
    sc.activation_time_constant = 0.01;
    tlbf_scenario_result res;
    int rc = tlbf_scenario_run(&sc, NULL, &res, &err);
    assert_int_equal(rc, TLBF_EINVAL);
    assert_non_null(strstr(err.message,
                           "variant 'constrained': actuation.activation_time_constant "
                           "needs a control rate"));
    tlbf_scenario_result_free(&res);
    /* an actuator on a coordinate the variant locks */
    sc.activation_time_constant = 0;
    free(sc.reserves[0]);
    sc.reserves[0] = tlbf_strdup("sternoclavicular_r2");
    free(sc.variants[0]);
    sc.variants[0] = tlbf_strdup("simple");
    sc.n_variants = 1;
    rc = tlbf_scenario_run(&sc, NULL, &res, &err);
    assert_int_equal(rc, TLBF_EINVAL);
    assert_non_null(strstr(err.message,
                           "variant 'simple': actuation.reserves: "
                           "'sternoclavicular_r2' is not an unlocked coordinate of "
                           "the model"));
    tlbf_scenario_result_free(&res);
    free(sc.variants[1]);
    sc.variants[1] = NULL;
    tlbf_scenario_free(&sc);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bad_actuation),
        cmocka_unit_test(test_activation_dynamics),
        cmocka_unit_test(test_fig7_muscles),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
