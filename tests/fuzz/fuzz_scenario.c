/* fuzz_scenario.c - libFuzzer target for the scenario reader
 * (tlbf_scenario_read_string, tlbf_scenario_read): any bytes give a scenario
 * or an error that follows the contract of fuzz_common.h. A scenario must
 * hold what the reader promises tlbf_scenario_run (docs/control.md):
 * at least one variant and task, task rows 1..TLBF_TASK_MAX_COORDS with
 * finite goals and finite non-negative gains, positive duration, output
 * interval and trajectory durations, accuracy in (0, 1). docs/fuzzing.md. */
#include "fuzz_common.h"
#include "tlbf_control.h"

#include <math.h>

static void check_task(const tlbf_scenario_task *t, int i)
{
    FUZZ_REQUIRE(t->name != NULL, "tasks[%d] has no name", i);
    FUZZ_REQUIRE(t->rows >= 1 && t->rows <= TLBF_TASK_MAX_COORDS, "tasks[%d].rows = %d", i,
                 t->rows);
    if (t->type == TLBF_TASK_COORDINATES) {
        for (int r = 0; r < t->rows; ++r)
            FUZZ_REQUIRE(t->coordinates && t->coordinates[r], "tasks[%d].coordinates[%d] NULL", i,
                         r);
    } else {
        FUZZ_REQUIRE(t->type == TLBF_TASK_STATION || t->type == TLBF_TASK_ORIENTATION,
                     "tasks[%d].type = %d", i, (int)t->type);
        FUZZ_REQUIRE(t->rows == 3 && t->body != NULL, "tasks[%d]: rows %d, body %p", i, t->rows,
                     (const void *)t->body);
        FUZZ_REQUIRE(tlbf_all_finite(t->point, 3), "tasks[%d].point not finite", i);
    }
    for (int r = 0; r < t->rows; ++r) {
        FUZZ_REQUIRE(isfinite(t->goal[r]), "tasks[%d].goal[%d] = %g", i, r, t->goal[r]);
        FUZZ_REQUIRE(isfinite(t->kp[r]) && t->kp[r] >= 0, "tasks[%d].kp[%d] = %g", i, r, t->kp[r]);
        FUZZ_REQUIRE(isfinite(t->kv[r]) && t->kv[r] >= 0, "tasks[%d].kv[%d] = %g", i, r, t->kv[r]);
    }
    FUZZ_REQUIRE(t->trajectory == TLBF_TRAJ_STEP ||
                     (t->trajectory == TLBF_TRAJ_MIN_JERK && t->trajectory_duration > 0 &&
                      isfinite(t->trajectory_duration)),
                 "tasks[%d].trajectory %d, duration %g", i, (int)t->trajectory,
                 t->trajectory_duration);
}

static void check_names(const tlbf_name_value *v, int n, const char *what)
{
    FUZZ_REQUIRE(n == 0 || v != NULL, "%s: %d entries, no array", what, n);
    for (int i = 0; i < n; ++i)
        FUZZ_REQUIRE(v[i].name && isfinite(v[i].value), "%s[%d] bad", what, i);
}

static void check_scenario(const tlbf_scenario *sc)
{
    FUZZ_REQUIRE(sc->source && sc->name && sc->description && sc->model, "a string is NULL");
    FUZZ_REQUIRE(sc->n_variants >= 1 && sc->variants != NULL, "%d variants", sc->n_variants);
    FUZZ_REQUIRE(sc->n_tasks >= 1 && sc->tasks != NULL, "%d tasks", sc->n_tasks);
    for (int i = 0; i < sc->n_tasks; ++i)
        check_task(&sc->tasks[i], i);
    for (int i = 0; i < sc->n_passive; ++i)
        FUZZ_REQUIRE(sc->passive[i] != NULL, "passive[%d] NULL", i);
    for (int i = 0; i < sc->n_passive_variant; ++i) {
        FUZZ_REQUIRE(sc->passive_variant_name[i] != NULL, "passive variant %d unnamed", i);
        for (int j = 0; j < sc->passive_variant_count[i]; ++j)
            FUZZ_REQUIRE(sc->passive_variant[i][j] != NULL, "passive.%s[%d] NULL",
                         sc->passive_variant_name[i], j);
    }
    check_names(sc->initial_q, sc->n_initial_q, "initial.q");
    check_names(sc->initial_u, sc->n_initial_u, "initial.u");
    check_names(sc->constraint_force, sc->n_constraint_force, "constraint_force");
    FUZZ_REQUIRE(isfinite(sc->duration) && sc->duration > 0, "duration %g", sc->duration);
    FUZZ_REQUIRE(sc->integrator.accuracy > 0 && sc->integrator.accuracy < 1, "accuracy %g",
                 sc->integrator.accuracy);
    FUZZ_REQUIRE(sc->integrator.constraint_tolerance >= 0 && sc->integrator.max_step >= 0,
                 "integrator tolerance %g, max step %g", sc->integrator.constraint_tolerance,
                 sc->integrator.max_step);
    FUZZ_REQUIRE(isfinite(sc->control_rate) && sc->control_rate >= 0, "control rate %g",
                 sc->control_rate);
    FUZZ_REQUIRE(isfinite(sc->output_interval) && sc->output_interval > 0, "output interval %g",
                 sc->output_interval);
    FUZZ_REQUIRE(sc->posture_kp >= 0 && sc->posture_kv >= 0, "posture gains %g %g", sc->posture_kp,
                 sc->posture_kv);
    for (int i = 0; i < sc->n_figure_torques; ++i)
        FUZZ_REQUIRE(sc->figure_torques[i] != NULL, "figure.torques[%d] NULL", i);
    for (int i = 0; i < sc->n_figure_rows; ++i)
        FUZZ_REQUIRE(sc->figure_rows[i] != NULL, "figure.task_rows[%d] NULL", i);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    tlbf_scenario sc;
    tlbf_error err;
    char *text = fuzz_text(data, size);
    int rc = tlbf_scenario_read_string(text, "fuzz_scenario.json", "models", &sc, &err);
    fuzz_check_result("tlbf_scenario_read_string", rc, &err, "fuzz_scenario.json");
    if (rc == TLBF_OK) {
        check_scenario(&sc);
        tlbf_scenario_free(&sc);
    }
    free(text);

    const char *path = fuzz_scratch_write(0, "fuzz_scenario.json", data, size);
    rc = tlbf_scenario_read(path, &sc, &err);
    fuzz_check_result("tlbf_scenario_read", rc, &err, path);
    if (rc == TLBF_OK) {
        check_scenario(&sc);
        tlbf_scenario_free(&sc);
    }
    (void)tlbf_scenario_file_is_scenario(path);
    return 0;
}
