/* test_effort_cli.c - `tlbf effort` (cli/cmd_effort.c): the JSON it prints
 * for a state given in degrees equals the library's quantities computed here
 * on the same state in radians (least-norm and QP activations through
 * tlbf_activation_qp with G = E^T, rhs = E^T (g + load), the capacity through
 * the manifold moment arms and the active gains of tlbf_muscle_forces);
 * bad input gives exact messages and exit codes. */
#include "tlbf_test_util.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tlbf_analysis.h"
#include "tlbf_dynamics.h"
#include "tlbf_model.h"
#include "tlbf_muscle.h"

#define OK(call)                                                                                   \
    do {                                                                                           \
        int rc_ = (call);                                                                          \
        if (rc_) fail_msg("%s -> %d: %s", #call, rc_, err.message);                                \
    } while (0)

static tlbf_error err;

static const char *state_names[] = {"elv_angle", "shoulder_elv", "shoulder_rot", "elbow_flexion",
                                    "pro_sup",   "deviation",    "flexion"};
static const double state_deg[] = {40, 60, -10, 50, 10, 0, 0};

/* A one-row state file in degrees (inDegrees=yes), columns by coordinate
 * name; `skip` leaves one column out (-1: none). */
static const char *write_state(int skip)
{
    static char path[4096];
    snprintf(path, sizeof path, "%s/state%d.sto", tlbf_test_tmpdir(), skip + 1);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "state\nversion=1\nnRows=1\nnColumns=%d\ninDegrees=yes\nendheader\ntime",
            skip >= 0 ? 7 : 8);
    for (int i = 0; i < 7; ++i)
        if (i != skip) fprintf(f, "\t%s", state_names[i]);
    fprintf(f, "\n0.25");
    for (int i = 0; i < 7; ++i)
        if (i != skip) fprintf(f, "\t%.17g", state_deg[i]);
    fprintf(f, "\n");
    fclose(f);
    return path;
}

static double num(json_t *v)
{
    return json_is_number(v) ? json_number_value(v) : INFINITY; /* null: inf */
}

/* The simple shoulder at a state, with the wrist's gravity taken by loads
 * (no muscle crosses the wrist): the CLI's numbers against the library's. */
static void test_effort_json(void **state)
{
    (void)state;
    const char *model = tlbf_test_source("models/shoulder_desapio13.json");
    tlbf_model_desc d;
    tlbf_system *sys;
    tlbf_state *st;
    tlbf_muscle_set *set;
    tlbf_effort *ws;
    OK(tlbf_model_read(model, "simple", NULL, &d, NULL, &err));
    OK(tlbf_system_build(&d, &sys, &err));
    OK(tlbf_state_create(sys, &st, &err));
    OK(tlbf_muscle_set_create(sys, TLBF_PATHS_ANALYTIC, &set, &err));
    OK(tlbf_effort_create(set, NULL, &ws, &err));
    int n = tlbf_system_n(sys), r = tlbf_muscle_set_count(set),
        p = tlbf_muscle_set_n_independent(set);
    double q[64] = {0}, g[64], E[64 * 64], G[64 * 64], rhs[64] = {0}, a[64], aln[64],
           load[64] = {0};
    for (int i = 0; i < 7; ++i) {
        int c = tlbf_system_find_coordinate(sys, state_names[i]);
        assert_true(c >= 0);
        q[c] = state_deg[i] * 3.14159265358979323846 / 180;
    }
    OK(tlbf_state_set_q(sys, st, q, &err));
    OK(tlbf_state_assemble(sys, st, &err));
    OK(tlbf_gravity(sys, st, g, &err));
    int dev = tlbf_system_find_coordinate(sys, "deviation"),
        flx = tlbf_system_find_coordinate(sys, "flexion");
    load[dev] = -g[dev];
    load[flx] = -g[flx];
    OK(tlbf_muscle_set_constraint_basis(set, st, E, &err));
    for (int k = 0; k < p; ++k)
        for (int j = 0; j < n; ++j) {
            G[k + p * j] = E[j + n * k];
            rhs[k] += E[j + n * k] * (g[j] + load[j]);
        }
    tlbf_effort_result res;
    int qrc = tlbf_activation_qp(ws, st, p, G, p, rhs, a, aln, &res, &err);
    assert_true(qrc == 0 || qrc == TLBF_EINFEASIBLE);
    char args[8192], *out = NULL, *errout = NULL;
    snprintf(args, sizeof args,
             "effort '%s' --variant simple --state '%s' --json "
             "--load deviation=%.17g --load flexion=%.17g",
             model, write_state(-1), load[dev], load[flx]);
    int rc = tlbf_test_run_tlbf(args, &out, &errout);
    if (rc) print_message("%s\n%s\n", out ? out : "", errout ? errout : "");
    assert_int_equal(rc, 0);
    json_error_t je;
    json_t *j = json_loads(out, 0, &je);
    assert_non_null(j);
    print_message("CLI: feasible %d, U %g, U least-norm %g (library: %d, %g, %g)\n",
                  json_is_true(json_object_get(j, "feasible")), num(json_object_get(j, "U")),
                  num(json_object_get(j, "U_least_norm")), res.feasible, res.U, res.U_least_norm);
    assert_int_equal(json_is_true(json_object_get(j, "feasible")), res.feasible);
    assert_near(num(json_object_get(j, "time")), 0.25, 0);
    if (res.feasible) assert_near_rel(num(json_object_get(j, "U")), res.U, 1e-9, 1e-12);
    assert_near_rel(num(json_object_get(j, "U_least_norm")), res.U_least_norm, 1e-9, 1e-12);
    json_t *ms = json_object_get(j, "muscles");
    assert_int_equal((int)json_array_size(ms), r);
    for (int i = 0; i < r; ++i) {
        json_t *m = json_array_get(ms, (size_t)i);
        assert_string_equal(json_string_value(json_object_get(m, "name")),
                            tlbf_muscle_set_desc(set, i)->name);
        assert_near(num(json_object_get(m, "activation")), a[i], 1e-9);
        assert_near(num(json_object_get(m, "least_norm_activation")), aln[i], 1e-9);
    }
    /* capacity against sum_i F_ii^2 r_i r_i^T */
    double R[64 * 64], ones[64];
    tlbf_muscle_eval ev[64];
    for (int i = 0; i < r; ++i)
        ones[i] = 1;
    OK(tlbf_muscle_moment_arms(set, st, NULL, R, &err));
    OK(tlbf_muscle_forces(set, st, ones, TLBF_TENDON_RIGID, ev, NULL, &err));
    json_t *C = json_object_get(j, "capacity");
    assert_int_equal((int)json_array_size(C), p);
    for (int k = 0; k < p; ++k)
        for (int l = 0; l < p; ++l) {
            double ref = 0;
            for (int i = 0; i < r; ++i)
                ref += ev[i].active_gain * ev[i].active_gain * R[i + r * k] * R[i + r * l];
            assert_near(num(json_array_get(json_array_get(C, (size_t)k), (size_t)l)), ref,
                        1e-9 * fmax(1.0, fabs(ref)));
        }
    json_decref(j);
    free(out);
    free(errout);
    tlbf_effort_free(ws);
    tlbf_muscle_set_free(set);
    tlbf_state_free(st);
    tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
}

/* Bad input: a state without an unlocked coordinate, a load on a
 * coordinate the variant does not have, no --state. */
static void test_effort_errors(void **state)
{
    (void)state;
    const char *model = tlbf_test_source("models/shoulder_desapio13.json");
    char args[8192], *out = NULL, *errout = NULL, expect[8192];
    const char *path = write_state(1);
    snprintf(args, sizeof args, "effort '%s' --variant simple --state '%s'", model, path);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &errout), 1);
    snprintf(expect, sizeof expect,
             "tlbf: error: effort: %s: the state has no column for coordinate(s) shoulder_elv\n",
             path);
    assert_non_null(strstr(errout, expect));
    free(out);
    free(errout);
    snprintf(args, sizeof args,
             "effort '%s' --variant simple --state '%s' --load sternoclavicular_r2=1", model,
             write_state(-1));
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &errout), 2);
    assert_non_null(strstr(errout,
                           "tlbf: error: effort: --load 'sternoclavicular_r2=1': "
                           "'sternoclavicular_r2' is not an unlocked coordinate of the "
                           "model\n"));
    free(out);
    free(errout);
    snprintf(args, sizeof args, "effort '%s'", model);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &errout), 2);
    assert_non_null(strstr(errout,
                           "tlbf: error: effort: --state FILE is required (see 'tlbf "
                           "effort --help')\n"));
    free(out);
    free(errout);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_effort_json),
        cmocka_unit_test(test_effort_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
