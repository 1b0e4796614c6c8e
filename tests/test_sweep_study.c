/* test_sweep_study.c - Monte Carlo studies of muscle parameters on the sweep
 * engine (core/analysis/study*.c, cli/cmd_study.c, docs/scaling.md):
 *   - the draws: reproducible per unit whatever the order, inside their
 *     intervals, with the uniform factors' sample mean and variance those
 *     of the distribution (a statistical check that can fail);
 *   - a unit's model is the base model with exactly its row's factors;
 *   - a unit recomputed alone (`tlbf so` on the model `--write-model`
 *     writes) gives its row's activation RMS, peak activation and peak force;
 *   - `--threads 2`, `mpirun -n 2` and a resumed run write study.csv and
 *     summary.json identical to the serial run's;
 *   - bad studies: exact codes and messages naming the file and line;
 *   - moment-arm studies: with no offset every row is the base model's
 *     moment arms by central differences of the path lengths, a unit's
 *     written model has its path points moved by exactly its draws, and
 *     `--threads 2` (and `mpirun -n 2`) write the serial run's files. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"
#include "tlbf_analysis.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define ARM26 "arm26/arm26.osim"
#define IK_MOTION                                                                                  \
    "arm26/reference_results_opensim-models/InverseKinematics/arm26_InverseKinematics.mot"

/* A study of arm26 over its IK motion (frames up to `to` s), written to the
 * test folder as `name`, with `parameters` as the JSON object's body. */
static const char *write_study(const char *name, int samples, double to, const char *parameters)
{
    static char path[4096];
    char model[2048], motion[2048];
    snprintf(model, sizeof model, "%s", tlbf_test_data(ARM26));
    snprintf(motion, sizeof motion, "%s", tlbf_test_data(IK_MOTION));
    snprintf(path, sizeof path, "%s/%s", tlbf_test_tmpdir(), name);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f,
            "{\"study\": \"test\", \"model\": \"%s\",\n"
            " \"motion\": \"%s\",\n"
            " \"static_optimization\": {\"lowpass_hz\": 6, \"to\": %g},\n"
            " \"samples\": %d, \"seed\": 7,\n"
            " \"parameters\": {%s}}\n",
            model, motion, to, samples, parameters);
    fclose(f);
    return path;
}

static const char *const default_parameters =
    "\"tendon_slack_length\": {\"distribution\": \"uniform\", \"min\": 0.95, \"max\": 1.05},\n"
    " \"max_isometric_force\": {\"distribution\": \"normal\", \"mean\": 1, \"sd\": 0.2, "
    "\"min\": 0.7, \"max\": 1.3}";

static void test_draws(void **state)
{
    (void)state;
    const char *path = write_study("draws.json", 2000, 0.1, default_parameters);
    tlbf_study st;
    tlbf_error err = {0};
    if (tlbf_study_read(path, &st, NULL, &err)) fail_msg("%s", err.message);
    /* the file's order is tendon, force; the draws' order is the fixed one */
    assert_int_equal(st.n_params, 2);
    assert_int_equal(st.params[0].which, 0);
    assert_int_equal(st.params[1].which, 2);
    assert_int_equal(st.n_drawn, 6);
    int nf = st.n_params * st.n_drawn;
    assert_int_equal(tlbf_study_unit_values(&st), nf + 3 * 6 + 3);
    double a[12], b[12], sum = 0, sq = 0;
    long n = 0;
    for (long u = 0; u < st.samples; ++u) {
        assert_int_equal(tlbf_study_draw(&st, u, a, &err), 0);
        for (int m = 0; m < st.n_drawn; ++m) {
            assert_in_range((long)(a[m] >= 0.7 && a[m] <= 1.3), 1, 1);
            double t = a[st.n_drawn + m];
            assert_in_range((long)(t >= 0.95 && t < 1.05), 1, 1);
            sum += t;
            sq += t * t;
            ++n;
        }
    }
    /* the uniform on [0.95, 1.05]: mean 1, variance 0.1^2 / 12; the sample
     * mean of 12000 draws is within 4 standard errors */
    double mean = sum / (double)n, var = sq / (double)n - mean * mean;
    assert_near(mean, 1.0, 4 * sqrt(0.01 / 12 / (double)n));
    assert_near_rel(var, 0.01 / 12, 0.05, 0);
    /* a unit's draws do not depend on which units were drawn before */
    assert_int_equal(tlbf_study_draw(&st, 1234, a, &err), 0);
    assert_int_equal(tlbf_study_draw(&st, 3, b, &err), 0);
    assert_int_equal(tlbf_study_draw(&st, 1234, b, &err), 0);
    assert_memory_equal(a, b, sizeof(double) * (size_t)nf);
    /* a unit's model: the base model's values times exactly its factors */
    tlbf_model_desc d;
    assert_int_equal(tlbf_study_model(&st, 1234, &d, &err), 0);
    for (int m = 0; m < st.n_drawn; ++m) {
        const tlbf_muscle_desc *base = &st.desc.muscles[st.drawn[m]],
                               *got = &d.muscles[st.drawn[m]];
        double f0 = base->max_isometric_force * a[m];
        double ts = base->tendon_slack_length * a[st.n_drawn + m];
        assert_memory_equal(&got->max_isometric_force, &f0, sizeof f0);
        assert_memory_equal(&got->tendon_slack_length, &ts, sizeof ts);
        assert_memory_equal(&got->optimal_fiber_length, &base->optimal_fiber_length,
                            sizeof(double));
    }
    tlbf_model_desc_free(&d);
    tlbf_study_free(&st);
}

static void same_files(const char *dir_a, const char *dir_b)
{
    const char *const names[2] = {"study.csv", "summary.json"};
    tlbf_test_assert_same_files(dir_a, dir_b, names, 2);
}

static char *run_study(const char *prefix, const char *study, const char *out, const char *extra,
                       int expect_status)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "%s'%s' study '%s' --out '%s' %s", prefix, tlbf_test_exe(), study,
             out, extra);
    char *output = NULL;
    int status = tlbf_test_run(cmd, &output);
    if (status != expect_status)
        fail_msg("%s: exit %d, expected %d\n%s", cmd, status, expect_status, output ? output : "");
    return output;
}

/* mpirun -n 2 writes the serial run's files (skipped without MPI). */
static void ranks_write_serial_files(const char *study, const char *serial, const char *ranks)
{
    if (!tlbf_sweep_mpi_built() || tlbf_test_run("command -v mpirun >/dev/null 2>&1", NULL)) {
        print_message("mpirun -n 2: skipped (no MPI)\n");
        return;
    }
    char *out =
        run_study("ASAN_OPTIONS=detect_leaks=0 mpirun --allow-run-as-root --oversubscribe -n 2 ",
                  study, ranks, "--restart --quiet", 0);
    assert_non_null(strstr(out, "on 2 ranks x 1 thread"));
    free(out);
    same_files(serial, ranks);
}

static void test_parallel_and_resumed_match_serial(void **state)
{
    (void)state;
    const char *study = write_study("par.json", 10, 0.4, default_parameters);
    const char *dir = tlbf_test_tmpdir();
    char serial[1024], threads[1024], ranks[1024], resumed[1024], journal[1100];
    snprintf(serial, sizeof serial, "%s/st_serial", dir);
    snprintf(threads, sizeof threads, "%s/st_threads2", dir);
    snprintf(ranks, sizeof ranks, "%s/st_ranks2", dir);
    snprintf(resumed, sizeof resumed, "%s/st_resumed", dir);
    char *out = run_study("", study, serial, "--threads 1 --restart --quiet", 0);
    assert_non_null(strstr(out,
                           "summary: 10 units (0 resumed from the journal, 10 computed, 0 "
                           "failed) on 1 rank x 1 thread"));
    free(out);
    out = run_study("", study, threads, "--threads 2 --restart --quiet", 0);
    assert_non_null(strstr(out, "on 1 rank x 2 threads"));
    free(out);
    same_files(serial, threads);
    /* a run cut to its first 4 units resumes the other 6 */
    free(run_study("", study, resumed, "--threads 2 --restart --quiet", 0));
    snprintf(journal, sizeof journal, "%s/sweep.journal", resumed);
    char *text = tlbf_test_slurp(journal), *p = text;
    for (int lines = 0; *p && lines < 5; ++p)
        lines += *p == '\n';
    FILE *f = fopen(journal, "w");
    fwrite(text, 1, (size_t)(p - text), f);
    fclose(f);
    free(text);
    out = run_study("", study, resumed, "--threads 2 --quiet", 0);
    assert_non_null(strstr(out, "summary: 10 units (4 resumed from the journal, 6 computed"));
    free(out);
    same_files(serial, resumed);
    ranks_write_serial_files(study, serial, ranks);
}

/* The activation and force tables `tlbf so` wrote. */
static void read_so_tables(const char *dir, tlbf_table *act, tlbf_table *force)
{
    char path[4200];
    tlbf_error err = {0};
    snprintf(path, sizeof path, "%s/arm26_StaticOptimization_activation.sto", dir);
    if (tlbf_table_read(path, act, &err)) fail_msg("%s", err.message);
    snprintf(path, sizeof path, "%s/arm26_StaticOptimization_force.sto", dir);
    if (tlbf_table_read(path, force, &err)) fail_msg("%s", err.message);
}

/* Field `column` of row `unit` of a CSV with a header line. */
static double csv_field(const char *csv, int unit, const char *column)
{
    char *text = tlbf_test_slurp(csv);
    char *line = strtok(text, "\n");
    int col = -1, k = 0;
    for (char *p = line; p; ++k) {
        char *comma = strchr(p, ',');
        size_t len = comma ? (size_t)(comma - p) : strlen(p);
        if (len == strlen(column) && !strncmp(p, column, len)) col = k;
        p = comma ? comma + 1 : NULL;
    }
    if (col < 0) fail_msg("%s: no column %s", csv, column);
    for (int u = 0; u <= unit; ++u)
        line = strtok(NULL, "\n");
    assert_non_null(line);
    char *p = line;
    for (k = 0; k < col; ++k)
        p = strchr(p, ',') + 1;
    double v = strtod(p, NULL);
    free(text);
    return v;
}

static void test_unit_recomputed_alone(void **state)
{
    (void)state;
    const char *study = write_study("alone.json", 6, 1e9, default_parameters);
    char dir[1024], csv[1100], model[1100], so_dir[1100], cmd[8192];
    snprintf(dir, sizeof dir, "%s/st_alone", tlbf_test_tmpdir());
    free(run_study("", study, dir, "--threads 2 --restart --quiet", 0));
    char *out = run_study("", study, dir, "--write-model 3", 0);
    free(out);
    snprintf(csv, sizeof csv, "%s/study.csv", dir);
    snprintf(model, sizeof model, "%s/unit3.json", dir);
    snprintf(so_dir, sizeof so_dir, "%s/so3", dir);
    snprintf(cmd, sizeof cmd, "'%s' so '%s' '%s' --lowpass 6 --out '%s'", tlbf_test_exe(), model,
             tlbf_test_data(IK_MOTION), so_dir);
    char *so_out = NULL;
    if (tlbf_test_run(cmd, &so_out) != 0) fail_msg("%s\n%s", cmd, so_out ? so_out : "");
    free(so_out);
    tlbf_table act, force;
    read_so_tables(so_dir, &act, &force);
    assert_int_equal(act.n_cols, 6);
    for (int c = 0; c < act.n_cols; ++c) {
        double sq = 0, peak_a = -INFINITY, peak_f = -INFINITY;
        for (int r = 0; r < act.n_rows; ++r) {
            double a = act.data[r * act.n_cols + c];
            sq += a * a;
            peak_a = fmax(peak_a, a);
            peak_f = fmax(peak_f, force.data[r * force.n_cols + c]);
        }
        char name[256];
        snprintf(name, sizeof name, "%s.activation_rms", act.labels[c]);
        assert_near_rel(csv_field(csv, 3, name), sqrt(sq / act.n_rows), 1e-15, 1e-300);
        snprintf(name, sizeof name, "%s.activation_peak", act.labels[c]);
        assert_near_rel(csv_field(csv, 3, name), peak_a, 1e-15, 1e-300);
        snprintf(name, sizeof name, "%s.force_peak", act.labels[c]);
        assert_near_rel(csv_field(csv, 3, name), peak_f, 1e-15, 1e-300);
    }
    assert_near(csv_field(csv, 3, "frames"), act.n_rows, 0);
    tlbf_table_free(&act);
    tlbf_table_free(&force);
}

static void expect_bad(const char *name, const char *parameters, int code, const char *text)
{
    const char *path = write_study(name, 4, 0.1, parameters);
    tlbf_study st;
    tlbf_error err = {0};
    assert_int_equal(tlbf_study_read(path, &st, NULL, &err), code);
    if (!strstr(err.message, text) || !strstr(err.message, path))
        fail_msg("message \"%s\" lacks \"%s\" or the path", err.message, text);
}

/* ------------------------------------------------- moment-arm studies */

/* A moment-arm study of arm26 about r_elbow_flex: `sweep` is the
 * "momentarms" object's body, `parameters` the parameters' body, `extra`
 * more keys (with a leading comma) or "". */
static const char *write_ma_study(const char *name, int samples, const char *sweep,
                                  const char *parameters, const char *extra)
{
    static char path[4096];
    char model[2048];
    snprintf(model, sizeof model, "%s", tlbf_test_data(ARM26));
    snprintf(path, sizeof path, "%s/%s", tlbf_test_tmpdir(), name);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f,
            "{\"study\": \"ma\", \"model\": \"%s\",\n"
            " \"momentarms\": {%s},\n"
            " \"samples\": %d, \"seed\": 11%s,\n"
            " \"parameters\": {%s}}\n",
            model, sweep, samples, extra, parameters);
    fclose(f);
    return path;
}

static const char *const ma_sweep =
    "\"coordinate\": \"r_elbow_flex\", \"from_deg\": 0, \"to_deg\": 130, \"steps\": 27";

/* Lengths of every muscle of sys at r_elbow_flex = deg (the rest at defaults). */
static void lengths_at(tlbf_muscle_set *set, tlbf_state *st, double *q, int swept, double rad,
                       double *length)
{
    const tlbf_system *sys = tlbf_muscle_set_system(set);
    tlbf_error err = {0};
    q[swept] = rad;
    if (tlbf_state_set_q(sys, st, q, &err) || tlbf_state_assemble(sys, st, &err) ||
        tlbf_muscle_paths(set, st, length, NULL, NULL, &err))
        fail_msg("%s", err.message);
}

/* r = -dl/dq by central differences (h = 1e-6 rad: truncation ~1e-13 m,
 * rounding ~1e-10 m) at rad, into r (n_muscles). */
static void fd_moment_arms(tlbf_muscle_set *set, tlbf_state *st, double *q, int swept, double rad,
                           double *r, int nm)
{
    const double h = 1e-6;
    double lp[64], lm[64];
    lengths_at(set, st, q, swept, rad + h, lp);
    lengths_at(set, st, q, swept, rad - h, lm);
    for (int m = 0; m < nm; ++m)
        r[m] = -(lp[m] - lm[m]) / (2 * h);
}

static void test_ma_rows_are_the_base_moment_arms(void **state)
{
    (void)state;
    /* no offset, and a tendon factor: neither moves a path */
    const char *path = write_ma_study(
        "ma_base.json", 3, ma_sweep,
        "\"path_point_offset\": {\"distribution\": \"normal\", \"sd\": 0},\n"
        " \"tendon_slack_length\": {\"distribution\": \"uniform\", \"min\": 0.9, \"max\": 1.1}",
        "");
    tlbf_study st;
    tlbf_error err = {0};
    if (tlbf_study_read(path, &st, NULL, &err)) fail_msg("%s", err.message);
    assert_int_equal(st.kind, TLBF_STUDY_MOMENT_ARMS);
    const int nm = st.n_muscles, nd = tlbf_study_draws(&st);
    assert_int_equal(nm, 6);
    assert_true(st.n_offsets > 0);
    assert_int_equal(tlbf_study_unit_values(&st), nd + 3 * nm + 1);
    /* the reference: the base model's paths, differenced */
    tlbf_system *sys = NULL;
    tlbf_muscle_set *set = NULL;
    tlbf_state *s = NULL;
    if (tlbf_system_build(&st.desc, &sys, &err) ||
        tlbf_muscle_set_create(sys, TLBF_PATHS_ANALYTIC, &set, &err) ||
        tlbf_state_create(sys, &s, &err))
        fail_msg("%s", err.message);
    double q[64], length[64], r[64], peak[64], lo[64], hi[64], mid[64];
    assert_true(tlbf_system_n(sys) <= 64);
    tlbf_state_get_q(sys, s, q);
    const int swept = tlbf_system_find_coordinate(sys, "r_elbow_flex");
    const double deg = 3.14159265358979323846 / 180;
    for (int m = 0; m < nm; ++m) {
        peak[m] = 0;
        lo[m] = INFINITY;
        hi[m] = -INFINITY;
    }
    for (int k = 0; k <= 27; ++k) {
        double rad = 130.0 * k / 27 * deg;
        fd_moment_arms(set, s, q, swept, rad, r, nm);
        lengths_at(set, s, q, swept, rad, length);
        for (int m = 0; m < nm; ++m) {
            peak[m] = fmax(peak[m], fabs(r[m]));
            lo[m] = fmin(lo[m], length[m]);
            hi[m] = fmax(hi[m], length[m]);
        }
    }
    fd_moment_arms(set, s, q, swept, 65 * deg, mid, nm);
    tlbf_sweep_ops ops;
    tlbf_study_sweep_ops(&st, &ops);
    for (long u = 0; u < st.samples; ++u) {
        tlbf_sweep_unit out = {0};
        if (ops.run(ops.user, NULL, u, &out, &err)) fail_msg("%s", err.message);
        assert_int_equal(out.n, nd + 3 * nm + 1);
        const double *v = out.values + nd;
        for (int m = 0; m < nm; ++m) {
            assert_near(v[3 * m], peak[m], 1e-7);
            assert_near(v[3 * m + 1], mid[m], 1e-7);
            assert_near(v[3 * m + 2], hi[m] - lo[m], 1e-12);
        }
        assert_near(v[3 * nm], 28, 0);
        /* the biceps flex the elbow, the triceps extend it */
        assert_true(v[3 * 3 + 1] > 0.02 && v[3 * 0 + 1] < -0.01);
        free(out.values);
    }
    tlbf_state_free(s);
    tlbf_muscle_set_free(set);
    tlbf_system_free(sys);
    tlbf_study_free(&st);
}

static void test_ma_written_model_has_the_draws(void **state)
{
    (void)state;
    const char *study =
        write_ma_study("ma_model.json", 8, ma_sweep,
                       "\"path_point_offset\": {\"distribution\": \"normal\", \"sd\": 0.002}", "");
    char dir[1024], model[1100];
    snprintf(dir, sizeof dir, "%s/ma_model", tlbf_test_tmpdir());
    free(run_study("", study, dir, "--write-model 5", 0));
    snprintf(model, sizeof model, "%s/unit5.json", dir);
    tlbf_study st;
    tlbf_model_desc d;
    tlbf_error err = {0};
    if (tlbf_study_read(study, &st, NULL, &err) ||
        tlbf_model_read(model, NULL, NULL, &d, NULL, &err))
        fail_msg("%s", err.message);
    double draws[512];
    assert_true(tlbf_study_draws(&st) <= 512);
    assert_int_equal(tlbf_study_draw(&st, 5, draws, &err), 0);
    int j = 0;
    double sq = 0;
    for (int m = 0; m < st.desc.n_muscles; ++m) {
        const tlbf_muscle_desc *base = &st.desc.muscles[m], *got = &d.muscles[m];
        assert_int_equal(got->n_points, base->n_points);
        for (int i = 0; i < base->n_points; ++i)
            for (int a = 0; a < 3 && base->points[i].type != TLBF_POINT_MOVING; ++a, ++j) {
                assert_near(got->points[i].location[a], base->points[i].location[a] + draws[j], 0);
                sq += draws[j] * draws[j];
            }
    }
    assert_int_equal(j, st.n_offsets);
    /* the draws are the normal's: their RMS is near its sd (n ~ 100) */
    assert_near_rel(sqrt(sq / j), 0.002, 0.3, 0);
    tlbf_model_desc_free(&d);
    tlbf_study_free(&st);
}

static void test_ma_parallel_matches_serial(void **state)
{
    (void)state;
    const char *study = write_ma_study(
        "ma_par.json", 12, ma_sweep,
        "\"path_point_offset\": {\"distribution\": \"normal\", \"sd\": 0.002},\n"
        " \"max_isometric_force\": {\"distribution\": \"uniform\", \"min\": 0.9, \"max\": 1.1}",
        "");
    const char *dir = tlbf_test_tmpdir();
    char serial[1024], threads[1024], ranks[1024];
    snprintf(serial, sizeof serial, "%s/ma_serial", dir);
    snprintf(threads, sizeof threads, "%s/ma_threads2", dir);
    snprintf(ranks, sizeof ranks, "%s/ma_ranks2", dir);
    free(run_study("", study, serial, "--threads 1 --restart --quiet", 0));
    char *out = run_study("", study, threads, "--threads 2 --restart --quiet", 0);
    assert_non_null(strstr(out,
                           "summary: 12 units (0 resumed from the journal, 12 computed, 0 "
                           "failed) on 1 rank x 2 threads"));
    free(out);
    same_files(serial, threads);
    char csv[1100];
    snprintf(csv, sizeof csv, "%s/study.csv", serial);
    assert_near(csv_field(csv, 4, "samples"), 28, 0);
    ranks_write_serial_files(study, serial, ranks);
}

static void expect_bad_ma(const char *name, const char *sweep, const char *extra, const char *text)
{
    const char *path = write_ma_study(
        name, 2, sweep, "\"path_point_offset\": {\"distribution\": \"normal\", \"sd\": 0.001}",
        extra);
    tlbf_study st;
    tlbf_error err = {0};
    assert_int_equal(tlbf_study_read(path, &st, NULL, &err), TLBF_EINVAL);
    if (!strstr(err.message, text) || strncmp(err.message, path, strlen(path)) != 0)
        fail_msg("message \"%s\" lacks \"%s\" or does not start with the path", err.message, text);
}

static void test_bad_ma_studies(void **state)
{
    (void)state;
    expect_bad_ma("ma_bad1.json", ma_sweep, ", \"static_optimization\": {}",
                  ".json:2: \"momentarms\": a study is either \"static_optimization\" or "
                  "\"momentarms\", not both");
    expect_bad_ma("ma_bad2.json",
                  "\"coordinate\": \"elbow\", \"from_deg\": 0, \"to_deg\": 130, \"steps\": 27", "",
                  ".json:2: momentarms: model ");
    expect_bad_ma("ma_bad2.json",
                  "\"coordinate\": \"elbow\", \"from_deg\": 0, \"to_deg\": 130, \"steps\": 27", "",
                  "arm26.osim has no coordinate \"elbow\"");
    expect_bad_ma("ma_bad3.json",
                  "\"coordinate\": \"r_elbow_flex\", \"from_deg\": 90, \"to_deg\": 10, "
                  "\"steps\": 4",
                  "", ".json:2: momentarms: \"to_deg\" 10 must be above \"from_deg\" 90");
    expect_bad_ma("ma_bad4.json", ma_sweep, ", \"motion\": \"q.mot\"",
                  ".json:3: \"motion\": a moment-arm study sweeps a coordinate, it takes no "
                  "motion");
}

static void test_bad_studies(void **state)
{
    (void)state;
    expect_bad("bad1.json", "\"max_isometric_force\": {\"distribution\": \"gamma\"}", TLBF_EINVAL,
               ":5: parameters: max_isometric_force: \"distribution\" must be \"uniform\" or "
               "\"normal\"");
    expect_bad(
        "bad2.json",
        "\"tendon_slack_length\": {\"distribution\": \"uniform\", \"min\": -0.1, \"max\": 1}",
        TLBF_EINVAL,
        ":5: parameters: tendon_slack_length: the factors must lie in an interval of "
        "positive numbers, not [-0.1, 1]");
    expect_bad("bad3.json",
               "\"max_isometric_force\": {\"distribution\": \"normal\", \"mean\": 1, \"sd\": 0.01, "
               "\"min\": 2, \"max\": 3}",
               TLBF_EINVAL, "[2, 3] holds almost none of the normal (mean 1, sd 0.01)");
    expect_bad("bad4.json", "\"fiber_length\": {\"distribution\": \"uniform\"}", TLBF_EINVAL,
               ":5: parameters: unknown key \"fiber_length\"");
}

/* Errors found before any model is read: no reference data needed. */
static void test_bad_study_keys(void **state)
{
    (void)state;
    char path[4096];
    snprintf(path, sizeof path, "%s/keys.json", tlbf_test_tmpdir());
    const char *texts[3] = {
        "{\"study\": \"k\", \"model\": \"m.osim\",\n \"samples\": 3, \"seed\": 1}\n",
        "{\"study\": \"k\", \"model\": \"m.osim\", \"motion\": \"q.mot\",\n \"samples\": 0, "
        "\"seed\": 1}\n",
        "{\"study\": \"k\", \"model\": \"m.osim\", \"motion\": \"q.mot\",\n \"samples\": 3, "
        "\"seed\": 1, \"sampels\": 4}\n"};
    const char *expect[3] = {"keys.json: \"motion\": expected the motion file (.mot or .sto)",
                             "keys.json:2: \"samples\": expected a whole number from 1 to 10^8",
                             "keys.json:2: study: unknown key \"sampels\""};
    for (int i = 0; i < 3; ++i) {
        FILE *f = fopen(path, "w");
        assert_non_null(f);
        fputs(texts[i], f);
        fclose(f);
        tlbf_study st;
        tlbf_error err = {0};
        assert_int_equal(tlbf_study_read(path, &st, NULL, &err), TLBF_EINVAL);
        if (!strstr(err.message, expect[i]) || strncmp(err.message, path, strlen(path)) != 0)
            fail_msg("message \"%s\" lacks \"%s\" or does not start with the path", err.message,
                     expect[i]);
    }
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bad_study_keys),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_draws),
        cmocka_unit_test(test_parallel_and_resumed_match_serial),
        cmocka_unit_test(test_unit_recomputed_alone),
        cmocka_unit_test(test_bad_studies),
        cmocka_unit_test(test_ma_rows_are_the_base_moment_arms),
        cmocka_unit_test(test_ma_written_model_has_the_draws),
        cmocka_unit_test(test_ma_parallel_matches_serial),
        cmocka_unit_test(test_bad_ma_studies),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, NULL, NULL);
}
