/* test_so.c - static optimization (tlbf_so_*, `tlbf so`): against OpenSim's
 * own StaticOptimization results for arm26 (physiological and not), the
 * legacy-header rule, the three QP solvers against each other frame by
 * frame on arm26 and on a motion of the shipped constrained shoulder, an
 * activation exponent of 3 against its own optimality conditions, and the
 * bad-input paths (missing coordinate, unmet frames, reserve files). */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"
#include "tlbf_analysis.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define OK(call) assert_int_equal((call), 0)

#define ARM26 "arm26/arm26.osim"
#define REF "arm26/reference_results_opensim-models/"
#define IK_MOTION REF "InverseKinematics/arm26_InverseKinematics.mot"
#define SO_REF REF "StaticOptimization/"
#define SHOULDER "models/shoulder_desapio13.json"

typedef struct model {
    tlbf_model_desc d;
    tlbf_system *sys;
} model;

static void model_open(model *m, const char *path, const char *variant)
{
    tlbf_error err;
    tlbf_error_clear(&err);
    memset(m, 0, sizeof *m);
    if (tlbf_model_read(path, variant, NULL, &m->d, NULL, &err) ||
        tlbf_system_build(&m->d, &m->sys, &err))
        fail_msg("%s: %s", path, err.message);
}

static void model_close(model *m)
{
    if (m->sys) tlbf_system_free(m->sys);
    tlbf_model_desc_free(&m->d);
}

/* Every frame's figures, as the solvers report them. */
#define MAX_FRAMES 400
typedef struct capture {
    int n;
    double time[MAX_FRAMES], objective[MAX_FRAMES], kkt[MAX_FRAMES], residual[MAX_FRAMES];
    int met[MAX_FRAMES], status[MAX_FRAMES];
} capture;

static int capture_frame(void *user, const tlbf_so_frame *fr, tlbf_error *err)
{
    (void)err;
    capture *c = user;
    if (c->n >= MAX_FRAMES) return TLBF_EINVAL;
    c->time[c->n] = fr->time;
    c->objective[c->n] = fr->objective;
    c->kkt[c->n] = fr->kkt;
    c->residual[c->n] = fr->residual;
    c->met[c->n] = fr->met;
    c->status[c->n] = (int)fr->status;
    c->n++;
    return 0;
}

static tlbf_table read_table(const char *path)
{
    tlbf_table t;
    tlbf_error err;
    tlbf_error_clear(&err);
    if (tlbf_table_read(path, &t, &err)) fail_msg("%s", err.message);
    return t;
}

/* The arm26 tutorial's setup: lowpass 6 Hz, exponent 2 (the setup file). */
static void arm26_options(tlbf_so_options *o, int physiology)
{
    tlbf_so_options_default(o);
    o->lowpass_hz = 6.0;
    o->physiology = physiology;
}

/* ------------------------------------------------ against OpenSim */

/* Per-muscle RMS of tlbf's column minus OpenSim's, rows matched by time. */
static void column_rms(const tlbf_table *ours, const tlbf_table *ref, int c, double *rms,
                       double *worst, double *worst_time)
{
    int rc = tlbf_table_find(ref, ours->labels[c]);
    assert_true(rc >= 0);
    assert_int_equal(ours->n_rows, ref->n_rows);
    double s = 0.0;
    *worst = 0.0;
    for (int k = 0; k < ours->n_rows; ++k) {
        assert_near(ours->time[k], ref->time[k], 1e-7);
        double d =
            ours->data[(size_t)k * ours->n_cols + c] - ref->data[(size_t)k * ref->n_cols + rc];
        s += d * d;
        if (fabs(d) > fabs(*worst)) {
            *worst = d;
            *worst_time = ours->time[k];
        }
    }
    *rms = sqrt(s / ours->n_rows);
}

/* Run arm26 and compare with OpenSim's folder; returns the worst RMS values. */
static void compare_arm26(int physiology, tlbf_opensim_rules rules, double *act_rms_max,
                          double *force_rms_max)
{
    model m;
    model_open(&m, tlbf_test_data(ARM26), NULL);
    tlbf_table motion = read_table(tlbf_test_data(IK_MOTION));
    tlbf_so_options o;
    arm26_options(&o, physiology);
    o.rules = rules;
    tlbf_table act, force;
    tlbf_so_summary sum;
    tlbf_error err;
    tlbf_error_clear(&err);
    if (tlbf_so_run_tables(m.sys, &motion, &o, &act, &force, &sum, NULL, &err))
        fail_msg("%s", err.message);
    assert_int_equal(sum.n_frames, 121);
    assert_int_equal(sum.n_unmet, 0);
    const char *folder =
        physiology ? SO_REF "PhysiologicalResults/" : SO_REF "NonphysiologicalResults/";
    char path[512];
    snprintf(path, sizeof path, "%sarm26_StaticOptimization_activation.sto", folder);
    tlbf_table ra = read_table(tlbf_test_data(path));
    snprintf(path, sizeof path, "%sarm26_StaticOptimization_force.sto", folder);
    tlbf_table rf = read_table(tlbf_test_data(path));
    assert_int_equal(act.n_cols, ra.n_cols);
    *act_rms_max = *force_rms_max = 0.0;
    for (int c = 0; c < act.n_cols; ++c) {
        assert_string_equal(act.labels[c], ra.labels[c]); /* OpenSim's column order */
        double ar, aw, at, fr, fw, ft;
        column_rms(&act, &ra, c, &ar, &aw, &at);
        column_rms(&force, &rf, c, &fr, &fw, &ft);
        print_message("%s %-8s activation RMS %.5f (worst %+.5f at t = %.4f), force RMS %.3f N "
                      "(worst %+.3f N at t = %.4f)\n",
                      !physiology                   ? "nonphysiological"
                      : rules == TLBF_OPENSIM_2 ? "opensim2        "
                                                : "opensim4        ",
                      act.labels[c], ar, aw, at, fr, fw, ft);
        *act_rms_max = fmax(*act_rms_max, ar);
        *force_rms_max = fmax(*force_rms_max, fr);
    }
    tlbf_table_free(&act);
    tlbf_table_free(&force);
    tlbf_table_free(&ra);
    tlbf_table_free(&rf);
    tlbf_table_free(&motion);
    model_close(&m);
}

static void test_arm26_nonphysiological(void **state)
{
    (void)state;
    double a, f;
    compare_arm26(0, TLBF_OPENSIM_AUTO, &a, &f);
    /* the tolerances */
    assert_below(a, 0.01);
    assert_below(f, 2.0);
}

/* OpenSim's physiological results were made by OpenSim 2.3 (the setup
 * files are version 20302): with OpenSim 2's force per unit activation the
 * issue's 0.01 and 2 N hold for every muscle (measured: 0.0020, 1.17 N). */
static void test_arm26_physiological(void **state)
{
    (void)state;
    double a, f;
    compare_arm26(1, TLBF_OPENSIM_2, &a, &f);
    assert_below(a, 0.01);
    assert_below(f, 2.0);
}

/* F_ii = force / activation at every frame, for each rule, against the
 * same ratio in OpenSim's physiological results (frames where both
 * activations exceed 1e-3, so that 8 printed digits give the ratio to
 * 1e-5): worst relative difference per rule. */
typedef struct ratio_check {
    const tlbf_table *ra, *rf;
    double worst;
    int compared;
    double act_sq[16]; /* per muscle: sum of squared activation differences */
} ratio_check;

static int check_ratio(void *user, const tlbf_so_frame *fr, tlbf_error *err)
{
    (void)err;
    ratio_check *rc = user;
    const tlbf_table *ra = rc->ra, *rf = rc->rf;
    if (fr->index >= ra->n_rows) return TLBF_EINVAL;
    for (int i = 0; i < fr->n_columns; ++i) {
        double a_ref = ra->data[(size_t)fr->index * ra->n_cols + i];
        double f_ref = rf->data[(size_t)fr->index * rf->n_cols + i];
        if (i < 16) rc->act_sq[i] += (fr->activation[i] - a_ref) * (fr->activation[i] - a_ref);
        if (a_ref <= 1e-3 || fr->activation[i] <= 1e-3) continue;
        double ours = fr->force[i] / fr->activation[i], theirs = f_ref / a_ref;
        rc->worst = fmax(rc->worst, fabs(ours - theirs) / theirs);
        rc->compared++;
    }
    return 0;
}

static double worst_ratio(const model *m, const tlbf_table *motion, tlbf_opensim_rules rules,
                          const tlbf_table *ra, const tlbf_table *rf, int *compared,
                          double *act_rms_max)
{
    tlbf_so_options o;
    arm26_options(&o, 1);
    o.rules = rules;
    ratio_check rc = {ra, rf, 0.0, 0, {0.0}};
    tlbf_so_summary sum;
    tlbf_error err;
    tlbf_error_clear(&err);
    if (tlbf_so_run(m->sys, motion, &o, check_ratio, &rc, &sum, NULL, &err))
        fail_msg("%s", err.message);
    assert_int_equal(sum.n_frames, 121);
    assert_int_equal((int)sum.rules, (int)rules);
    *compared = rc.compared;
    *act_rms_max = 0.0;
    for (int i = 0; i < 16; ++i)
        *act_rms_max = fmax(*act_rms_max, sqrt(rc.act_sq[i] / sum.n_frames));
    return rc.worst;
}

static void test_arm26_force_per_activation(void **state)
{
    (void)state;
    model m;
    model_open(&m, tlbf_test_data(ARM26), NULL);
    tlbf_table motion = read_table(tlbf_test_data(IK_MOTION));
    tlbf_table ra =
        read_table(tlbf_test_data(SO_REF "PhysiologicalResults/arm26_StaticOptimization_activation.sto"));
    tlbf_table rf =
        read_table(tlbf_test_data(SO_REF "PhysiologicalResults/arm26_StaticOptimization_force.sto"));
    int n2, n4;
    double a2, a4;
    double w2 = worst_ratio(&m, &motion, TLBF_OPENSIM_2, &ra, &rf, &n2, &a2);
    double w4 = worst_ratio(&m, &motion, TLBF_OPENSIM_4, &ra, &rf, &n4, &a4);
    print_message("F_ii against OpenSim 2.3's force / activation: OpenSim 2's rule %.2e over %d "
                  "values, OpenSim 4's %.2e over %d; worst activation RMS %.5f and %.5f\n",
                  w2, n2, w4, n4, a2, a4);
    /* OpenSim 4's formula, the default for this version-40000 file, misses
     * the 0.01 (BIClong, 0.0197 measured): held there so that a
     * change shows */
    assert_below(a2, 0.01);
    assert_true(a4 > 0.015 && a4 < 0.02);
    /* 2.4e-5 measured; OpenSim stops its fibre equilibrium at 0.01 N */
    assert_true(n2 > 400);
    assert_below(w2, 1e-3);
    assert_true(w4 > 0.1); /* 18 % measured: the other formula is far off */
    tlbf_table_free(&ra);
    tlbf_table_free(&rf);
    tlbf_table_free(&motion);
    model_close(&m);
}

static void set_document_version(tlbf_model_desc *d, const char *version)
{
    for (int k = 0; k < d->n_metadata; ++k)
        if (strcmp(d->metadata_keys[k], "opensim_document_version") == 0) {
            free(d->metadata_values[k]);
            d->metadata_values[k] = tlbf_strdup(version);
            return;
        }
    fail_msg("no opensim_document_version in the model's metadata");
}

/* The default follows the model file's version, with a note; the explicit
 * rules and their errors. */
static void test_physiology_rules(void **state)
{
    (void)state;
    tlbf_table motion = read_table(tlbf_test_data(IK_MOTION));
    tlbf_error err;
    tlbf_error_clear(&err);
    char path[512], want[1024];
    snprintf(path, sizeof path, "%s", tlbf_test_data(ARM26));
    for (int legacy = 0; legacy < 2; ++legacy) {
        model m;
        memset(&m, 0, sizeof m);
        OK(tlbf_model_read(path, NULL, NULL, &m.d, NULL, &err));
        if (legacy) set_document_version(&m.d, "20302");
        OK(tlbf_system_build(&m.d, &m.sys, &err));
        tlbf_so_options o;
        arm26_options(&o, 1);
        o.t_to = 0.05;
        tlbf_notes notes = {0, NULL};
        tlbf_so_summary sum;
        OK(tlbf_so_run(m.sys, &motion, &o, NULL, NULL, &sum, &notes, &err));
        assert_int_equal((int)sum.rules, legacy ? TLBF_OPENSIM_2 : TLBF_OPENSIM_4);
        assert_int_equal(notes.count, 1);
        if (legacy)
            snprintf(want, sizeof want,
                     "%s: an OpenSim 2 document (version 20302): static optimization's force per "
                     "unit activation is OpenSim 2's isokinetic force (elastic tendon, passive "
                     "force included) (--physiology opensim4 gives OpenSim 4's)",
                     path);
        else
            snprintf(want, sizeof want,
                     "%s: an OpenSim 4 document (version 40000): static optimization's force per "
                     "unit activation is OpenSim 4's rigid-tendon active fibre force "
                     "(--physiology opensim2 gives OpenSim 2's)",
                     path);
        assert_string_equal(notes.lines[0], want);
        tlbf_notes_free(&notes);
        /* without physiology both rules give F0: no note */
        o.physiology = 0;
        OK(tlbf_so_run(m.sys, &motion, &o, NULL, NULL, &sum, &notes, &err));
        assert_int_equal(notes.count, 0);
        /* OpenSim 2's F_ii holds the passive force already */
        o.physiology = 1;
        o.rules = TLBF_OPENSIM_2;
        o.count_passive = 1;
        assert_int_equal(tlbf_so_run(m.sys, &motion, &o, NULL, NULL, &sum, NULL, &err),
                         TLBF_EINVAL);
        assert_string_equal(err.message,
                            "static optimization: --count-passive does not go with OpenSim 2's "
                            "physiology, whose force per unit activation already includes the "
                            "passive fibre force");
        model_close(&m);
    }
    /* a legacy file with another muscle class keeps OpenSim 4's rule; asked
     * for OpenSim 2's, it is refused naming the muscle */
    model m;
    memset(&m, 0, sizeof m);
    OK(tlbf_model_read(path, NULL, NULL, &m.d, NULL, &err));
    set_document_version(&m.d, "20302");
    free(m.d.muscles[4].class_name);
    m.d.muscles[4].class_name = tlbf_strdup("Millard2012EquilibriumMuscle");
    OK(tlbf_system_build(&m.d, &m.sys, &err));
    tlbf_so_options o;
    arm26_options(&o, 1);
    o.t_to = 0.05;
    tlbf_notes notes = {0, NULL};
    tlbf_so_summary sum;
    OK(tlbf_so_run(m.sys, &motion, &o, NULL, NULL, &sum, &notes, &err));
    assert_int_equal((int)sum.rules, TLBF_OPENSIM_4);
    assert_int_equal(notes.count, 1);
    snprintf(want, sizeof want,
             "%s: an OpenSim 2 document (version 20302) whose muscle 'BICshort' is a "
             "Millard2012EquilibriumMuscle, which tlbf models as OpenSim 4 does: static "
             "optimization's force per unit activation is OpenSim 4's rigid-tendon active fibre "
             "force (--physiology opensim2 gives OpenSim 2's)",
             path);
    assert_string_equal(notes.lines[0], want);
    tlbf_notes_free(&notes);
    o.rules = TLBF_OPENSIM_2;
    assert_int_equal(tlbf_so_run(m.sys, &motion, &o, NULL, NULL, &sum, NULL, &err),
                     TLBF_EUNSUPPORTED);
    snprintf(want, sizeof want,
             "%s: muscle 'BICshort' is a Millard2012EquilibriumMuscle: OpenSim 2's static "
             "optimization physiology exists for Thelen2003Muscle only (use --physiology "
             "opensim4)",
             path);
    assert_string_equal(err.message, want);
    model_close(&m);
    tlbf_table_free(&motion);
}

/* OpenSim's own forces, through tlbf's moment arms, give the inverse
 * dynamics moments: the geometry both sides use is the same, so any gap
 * above is in the force per unit activation, not in the paths. */
static void test_arm26_reference_forces_balance(void **state)
{
    (void)state;
    model m;
    model_open(&m, tlbf_test_data(ARM26), NULL);
    tlbf_table motion = read_table(tlbf_test_data(IK_MOTION));
    tlbf_table rf = read_table(
        tlbf_test_data(SO_REF "PhysiologicalResults/arm26_StaticOptimization_force.sto"));
    tlbf_table id =
        read_table(tlbf_test_data(REF "InverseDynamics/FilteredResults/arm26_InverseDynamics.sto"));
    tlbf_error err;
    tlbf_error_clear(&err);
    const int n = tlbf_system_n(m.sys);
    int cols[2], rot[2] = {1, 1};
    for (int j = 0; j < n; ++j)
        cols[j] = tlbf_table_find(&motion, tlbf_system_coordinate_name(m.sys, j));
    tlbf_invdyn_options io = {.lowpass_hz = 6.0, .source = "ik"};
    tlbf_kinematics kin;
    OK(tlbf_invdyn_kinematics(&motion, n, cols, rot, &io, &kin, &err));
    tlbf_muscle_set *set;
    OK(tlbf_muscle_set_create(m.sys, TLBF_PATHS_ANALYTIC, &set, &err));
    tlbf_state *st;
    OK(tlbf_state_create(m.sys, &st, &err));
    const int r = tlbf_muscle_set_count(set);
    double arms[6 * 2], worst[2] = {0.0, 0.0};
    for (int k = 0; k < kin.n_times; ++k) {
        OK(tlbf_state_set_q(m.sys, st, kin.q + (size_t)k * n, &err));
        OK(tlbf_muscle_moment_arms(set, st, NULL, arms, &err));
        for (int j = 0; j < n; ++j) {
            double tau = 0.0;
            for (int i = 0; i < r; ++i)
                tau += arms[i + r * j] * rf.data[(size_t)k * rf.n_cols + i];
            worst[j] = fmax(worst[j], fabs(tau - id.data[(size_t)k * id.n_cols + j]));
        }
    }
    print_message("OpenSim's SO forces x tlbf's moment arms vs OpenSim's ID: max %.3g N m "
                  "(shoulder), %.3g N m (elbow)\n",
                  worst[0], worst[1]);
    /* forces printed to 8 digits, moments 2.7 N m: 1e-3 is a tenth of a
     * percent. At the shoulder the two programs' moment arms differ by
     * design over the ellipsoid wraps: OpenSim maps a tension through its
     * wrap plane's tangent points, tlbf through -dl/dq exactly, which over
     * an ellipsoid are not the same (docs/paths.md); 3.3e-2 N m measured
     * (3.8e-3 while tlbf used OpenSim's mapping too). */
    assert_below(worst[1], 1e-3);
    assert_below(worst[0], 5e-2);
    tlbf_state_free(st);
    tlbf_muscle_set_free(set);
    tlbf_kinematics_free(&kin);
    tlbf_table_free(&id);
    tlbf_table_free(&rf);
    tlbf_table_free(&motion);
    model_close(&m);
}

/* --------------------------------------------------- legacy header */

/* arm26's IK motion written SIMM-style (no version line, no inDegrees) next
 * to the original: both read as degrees, and give bit-identical inverse
 * dynamics and static optimization. */
static void write_simm_copy(const tlbf_table *t, const char *path)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "%s\nnRows=%d\nnColumns=%d\nendheader\ntime", "arm26_simm", t->n_rows,
            t->n_cols + 1);
    for (int c = 0; c < t->n_cols; ++c)
        fprintf(f, "\t%s", t->labels[c]);
    fprintf(f, "\n");
    for (int k = 0; k < t->n_rows; ++k) {
        fprintf(f, "%.17g", t->time[k]);
        for (int c = 0; c < t->n_cols; ++c)
            fprintf(f, "\t%.17g", t->data[(size_t)k * t->n_cols + c]);
        fprintf(f, "\n");
    }
    fclose(f);
}

static void assert_tables_identical(const tlbf_table *a, const tlbf_table *b)
{
    assert_int_equal(a->n_rows, b->n_rows);
    assert_int_equal(a->n_cols, b->n_cols);
    for (int k = 0; k < a->n_rows; ++k) {
        assert_true(a->time[k] == b->time[k]);
        for (int c = 0; c < a->n_cols; ++c)
            if (a->data[(size_t)k * a->n_cols + c] != b->data[(size_t)k * b->n_cols + c])
                fail_msg("row %d column %s: %.17g vs %.17g", k, a->labels[c],
                         a->data[(size_t)k * a->n_cols + c], b->data[(size_t)k * b->n_cols + c]);
    }
}

static void test_legacy_header(void **state)
{
    (void)state;
    model m;
    model_open(&m, tlbf_test_data(ARM26), NULL);
    tlbf_table orig = read_table(tlbf_test_data(IK_MOTION));
    assert_int_equal(orig.in_degrees, 1);
    char path[600];
    snprintf(path, sizeof path, "%s/arm26_simm.mot", tlbf_test_tmpdir());
    write_simm_copy(&orig, path);
    tlbf_table simm = read_table(path);
    assert_int_equal(simm.version, 0);
    assert_int_equal(simm.in_degrees, 1); /* OpenSim: SIMM motion files are in degrees */
    assert_non_null(simm.unit_note);
    assert_non_null(strstr(simm.unit_note, "degrees"));
    tlbf_error err;
    tlbf_error_clear(&err);
    tlbf_invdyn_options io = {.lowpass_hz = 6.0};
    tlbf_table id1, id2;
    OK(tlbf_invdyn_run(m.sys, &orig, &io, &id1, NULL, &err));
    OK(tlbf_invdyn_run(m.sys, &simm, &io, &id2, NULL, &err));
    assert_tables_identical(&id1, &id2);
    tlbf_so_options o;
    arm26_options(&o, 1);
    tlbf_table a1, f1, a2, f2;
    OK(tlbf_so_run_tables(m.sys, &orig, &o, &a1, &f1, NULL, NULL, &err));
    OK(tlbf_so_run_tables(m.sys, &simm, &o, &a2, &f2, NULL, NULL, &err));
    assert_tables_identical(&a1, &a2);
    assert_tables_identical(&f1, &f2);
    /* and radians would have been very different: the rule matters */
    double peak = 0.0;
    for (int k = 0; k < id1.n_rows; ++k)
        peak = fmax(peak, fabs(id1.data[(size_t)k * id1.n_cols + 1]));
    assert_near(peak, 2.725, 0.01);
    tlbf_table *tabs[] = {&id1, &id2, &a1, &f1, &a2, &f2, &orig, &simm};
    for (size_t i = 0; i < sizeof tabs / sizeof tabs[0]; ++i)
        tlbf_table_free(tabs[i]);
    model_close(&m);
}

/* ------------------------------------------------------ solvers */

static void run_capture(const model *m, const tlbf_table *motion, tlbf_so_options *o,
                        tlbf_qp_solver solver, capture *c)
{
    tlbf_error err;
    tlbf_error_clear(&err);
    o->solver = solver;
    memset(c, 0, sizeof *c);
    tlbf_so_summary sum;
    if (tlbf_so_run(m->sys, motion, o, capture_frame, c, &sum, NULL, &err))
        fail_msg("%s: %s", tlbf_qp_solver_name(solver), err.message);
    assert_int_equal(sum.n_unmet, 0);
}

/* sphere, active-set and Ipopt on every frame: objectives within 1e-8
 * (relative), each certificate (relative KKT residuals) at most 1e-9. */
static void solvers_agree(const model *m, const tlbf_table *motion, tlbf_so_options *o,
                          const char *what)
{
    static capture c[3];
    const tlbf_qp_solver solvers[3] = {TLBF_QP_ACTIVE_SET, TLBF_QP_SPHERE, TLBF_QP_IPOPT};
    for (int s = 0; s < 3; ++s)
        run_capture(m, motion, o, solvers[s], &c[s]);
    double worst_obj[3] = {0}, worst_kkt[3] = {0};
    for (int s = 0; s < 3; ++s) {
        assert_int_equal(c[s].n, c[0].n);
        for (int k = 0; k < c[0].n; ++k) {
            double rel = fabs(c[s].objective[k] - c[0].objective[k]) / c[0].objective[k];
            worst_obj[s] = fmax(worst_obj[s], rel);
            worst_kkt[s] = fmax(worst_kkt[s], c[s].kkt[k]);
            assert_int_equal(c[s].status[k], TLBF_QP_OPTIMAL);
        }
        print_message("%s, %d frames, %-10s: objective vs active-set max %.2e, KKT max %.2e\n",
                      what, c[0].n, tlbf_qp_solver_name(solvers[s]), worst_obj[s], worst_kkt[s]);
    }
    for (int s = 0; s < 3; ++s) {
        assert_below(worst_obj[s], 1e-8);
        assert_below(worst_kkt[s], 1e-9);
    }
}

static void test_arm26_solvers_agree(void **state)
{
    (void)state;
    model m;
    model_open(&m, tlbf_test_data(ARM26), NULL);
    tlbf_table motion = read_table(tlbf_test_data(IK_MOTION));
    tlbf_so_options o;
    for (int phys = 0; phys <= 1; ++phys) {
        arm26_options(&o, phys);
        solvers_agree(&m, &motion, &o, phys ? "arm26 physiological" : "arm26 nonphysiological");
    }
    tlbf_table_free(&motion);
    model_close(&m);
}

/* A smooth motion of the shipped constrained shoulder: the independent
 * coordinates move, the dependent ones follow the couplings. */
static void shoulder_motion(const model *m, int frames, tlbf_table *t)
{
    const int n = tlbf_system_n(m->sys);
    const char *labels[32];
    for (int j = 0; j < n; ++j)
        labels[j] = tlbf_system_coordinate_name(m->sys, j);
    tlbf_error err;
    tlbf_error_clear(&err);
    OK(tlbf_table_init(t, "shoulder motion", n, labels, 0, &err));
    tlbf_state *st;
    OK(tlbf_state_create(m->sys, &st, &err));
    double q[32];
    for (int k = 0; k < frames; ++k) {
        const double time = k / (frames - 1.0), w = 3.14159265358979 * time;
        tlbf_state_get_q(m->sys, st, q);
        for (int j = 0; j < n; ++j) {
            const char *c = labels[j];
            if (!strcmp(c, "elv_angle")) q[j] = 0.4 + 0.2 * sin(w);
            if (!strcmp(c, "shoulder_elv")) q[j] = 0.25 + 0.3 * (1 - cos(w)) / 2;
            if (!strcmp(c, "shoulder_rot")) q[j] = -0.1 + 0.15 * sin(w);
            if (!strcmp(c, "elbow_flexion")) q[j] = 0.5 + 0.6 * (1 - cos(w)) / 2;
        }
        OK(tlbf_state_set_q(m->sys, st, q, &err));
        OK(tlbf_state_assemble(m->sys, st, &err));
        tlbf_state_get_q(m->sys, st, q);
        OK(tlbf_table_append(t, time, q, &err));
    }
    tlbf_state_free(st);
}

/* Reserves on the coordinates no shoulder muscle spans (forearm, wrist). */
static void forearm_reserves(const model *m, tlbf_so_reserves *res, tlbf_so_reserve *items)
{
    const char *names[] = {"pro_sup", "deviation", "flexion"};
    res->count = 0;
    res->items = items;
    for (int i = 0; i < 3; ++i) {
        int c = tlbf_system_find_coordinate(m->sys, names[i]);
        assert_true(c >= 0);
        items[res->count++] = (tlbf_so_reserve){(char *)names[i], c, 1.0, -INFINITY, INFINITY};
    }
}

static void test_shoulder_solvers_agree(void **state)
{
    (void)state;
    model m;
    model_open(&m, tlbf_test_source(SHOULDER), "constrained");
    tlbf_table motion;
    shoulder_motion(&m, 41, &motion);
    tlbf_so_reserves res;
    tlbf_so_reserve items[3];
    forearm_reserves(&m, &res, items);
    tlbf_so_options o;
    tlbf_so_options_default(&o);
    o.reserves = &res;
    o.physiology = 0;
    solvers_agree(&m, &motion, &o, "shoulder (constrained) nonphysiological");
    o.physiology = 1;
    solvers_agree(&m, &motion, &o, "shoulder (constrained) physiological");
    tlbf_table_free(&motion);
    model_close(&m);
}

/* ------------------------------------------- activation exponent 3 */

typedef struct keep_frames {
    int n, cols;
    double time[MAX_FRAMES], act[MAX_FRAMES][8];
} keep_frames;

static int keep_frame(void *user, const tlbf_so_frame *fr, tlbf_error *err)
{
    (void)err;
    keep_frames *k = user;
    if (k->n >= MAX_FRAMES || fr->n_columns > 8) return TLBF_EINVAL;
    k->cols = fr->n_columns;
    k->time[k->n] = fr->time;
    memcpy(k->act[k->n], fr->activation, (size_t)fr->n_columns * sizeof(double));
    k->n++;
    return 0;
}

/* Muscles clearly inside (0, 1): with P = 3 the gradient vanishes at 0, so
 * a muscle whose optimum is 0 is degenerate and Ipopt leaves it at 1e-5 or
 * so; those are checked by the sign condition instead. */
#define SO_INSIDE 1e-3
/* P = 3 without physiology through Ipopt, checked against the first-order
 * conditions of the convex problem (sufficient for its global optimum): at
 * every frame P a_i^(P-1) = (R F0)_i^T lambda for the muscles inside
 * (0, 1), with lambda from a least-squares fit over them, and
 * (R F0)_i^T lambda <= P a_i^(P-1) (a non-negative bound multiplier) for
 * the others; R are tlbf's moment arms. */
static void test_arm26_exponent_3(void **state)
{
    (void)state;
    model m;
    model_open(&m, tlbf_test_data(ARM26), NULL);
    tlbf_table motion = read_table(tlbf_test_data(IK_MOTION));
    tlbf_so_options o;
    arm26_options(&o, 0);
    o.exponent = 3.0;
    o.solver = TLBF_QP_IPOPT;
    static keep_frames kf;
    memset(&kf, 0, sizeof kf);
    tlbf_error err;
    tlbf_error_clear(&err);
    tlbf_so_summary sum;
    if (tlbf_so_run(m.sys, &motion, &o, keep_frame, &kf, &sum, NULL, &err))
        fail_msg("%s", err.message);
    assert_int_equal(kf.n, 121);
    /* the frames' q on the same grid */
    const int n = tlbf_system_n(m.sys), r = kf.cols;
    int cols[2], rot[2] = {1, 1};
    for (int j = 0; j < n; ++j)
        cols[j] = tlbf_table_find(&motion, tlbf_system_coordinate_name(m.sys, j));
    tlbf_invdyn_options io = {.lowpass_hz = 6.0};
    tlbf_kinematics kin;
    OK(tlbf_invdyn_kinematics(&motion, n, cols, rot, &io, &kin, &err));
    assert_int_equal(kin.n_times, kf.n);
    tlbf_muscle_set *set;
    OK(tlbf_muscle_set_create(m.sys, TLBF_PATHS_ANALYTIC, &set, &err));
    tlbf_state *st;
    OK(tlbf_state_create(m.sys, &st, &err));
    double worst_stat = 0.0, worst_sign = 0.0, arms[6 * 2];
    for (int k = 0; k < kf.n; ++k) {
        OK(tlbf_state_set_q(m.sys, st, kin.q + (size_t)k * n, &err));
        OK(tlbf_muscle_moment_arms(set, st, NULL, arms, &err));
        double col[6][2], g[6], scale = 0.0;
        for (int i = 0; i < r; ++i) {
            const double F0 = tlbf_muscle_set_desc(set, i)->max_isometric_force, a = kf.act[k][i];
            for (int j = 0; j < n; ++j)
                col[i][j] = arms[i + r * j] * F0;
            g[i] = 3.0 * a * a;
            scale = fmax(scale, g[i]);
        }
        /* lambda: least squares of col_i^T lambda = g_i over the inside ones */
        double N[2][2] = {{0, 0}, {0, 0}}, b[2] = {0, 0};
        for (int i = 0; i < r; ++i) {
            if (!(kf.act[k][i] > SO_INSIDE && kf.act[k][i] < 1 - SO_INSIDE)) continue;
            for (int p = 0; p < 2; ++p) {
                b[p] += col[i][p] * g[i];
                for (int q = 0; q < 2; ++q)
                    N[p][q] += col[i][p] * col[i][q];
            }
        }
        double det = N[0][0] * N[1][1] - N[0][1] * N[1][0];
        assert_true(fabs(det) > 0);
        double lam[2] = {(N[1][1] * b[0] - N[0][1] * b[1]) / det,
                         (N[0][0] * b[1] - N[1][0] * b[0]) / det};
        for (int i = 0; i < r; ++i) {
            double s = col[i][0] * lam[0] + col[i][1] * lam[1];
            if (kf.act[k][i] > SO_INSIDE)
                worst_stat = fmax(worst_stat, fabs(s - g[i]) / scale);
            else
                worst_sign = fmax(worst_sign, (s - g[i]) / scale);
        }
    }
    print_message("exponent 3: stationarity max %.2e, sign condition max %.2e (relative), %d "
                  "frames not optimal\n",
                  worst_stat, worst_sign, sum.n_not_optimal);
    assert_below(worst_stat, 1e-9);
    assert_below(worst_sign, 1e-9);
    tlbf_state_free(st);
    tlbf_muscle_set_free(set);
    tlbf_kinematics_free(&kin);
    tlbf_table_free(&motion);
    model_close(&m);
}

/* --------------------------------------------------------- the CLI */

static char *run_cli(const char *args, int *status, char **errout)
{
    char *out = NULL;
    *status = tlbf_test_run_tlbf(args, &out, errout);
    return out;
}

/* `tlbf so` writes OpenSim's two files, with the reference's columns, the
 * same numbers as the library. */
static void test_cli_arm26(void **state)
{
    (void)state;
    char args[2400], dir[600], path[700];
    snprintf(dir, sizeof dir, "%s/so-cli", tlbf_test_tmpdir());
    snprintf(args, sizeof args, "so %s %s --lowpass 6 --out %s", tlbf_test_data(ARM26),
             tlbf_test_data(IK_MOTION), dir);
    int status;
    char *err = NULL, *out = run_cli(args, &status, &err);
    assert_int_equal(status, 0);
    assert_non_null(strstr(out, "6 muscles + 0 reserves x 121 frames"));
    snprintf(path, sizeof path, "%s/arm26_StaticOptimization_activation.sto", dir);
    tlbf_table a = read_table(path);
    snprintf(path, sizeof path, "%s/arm26_StaticOptimization_force.sto", dir);
    tlbf_table f = read_table(path);
    assert_string_equal(a.name, "Static Optimization");
    model m;
    model_open(&m, tlbf_test_data(ARM26), NULL);
    tlbf_table motion = read_table(tlbf_test_data(IK_MOTION));
    tlbf_so_options o;
    arm26_options(&o, 1);
    tlbf_table la, lf;
    tlbf_error e;
    tlbf_error_clear(&e);
    OK(tlbf_so_run_tables(m.sys, &motion, &o, &la, &lf, NULL, NULL, &e));
    assert_int_equal(a.n_rows, la.n_rows);
    for (int k = 0; k < a.n_rows; ++k)
        for (int c = 0; c < a.n_cols; ++c) {
            assert_near(a.data[(size_t)k * a.n_cols + c], la.data[(size_t)k * la.n_cols + c],
                        1e-12);
            assert_near(f.data[(size_t)k * f.n_cols + c], lf.data[(size_t)k * lf.n_cols + c], 1e-9);
        }
    tlbf_table_free(&a);
    tlbf_table_free(&f);
    tlbf_table_free(&la);
    tlbf_table_free(&lf);
    tlbf_table_free(&motion);
    model_close(&m);
    free(out);
    free(err);
}

/* The documented command for OpenSim's physiological results
 * (docs/static-optimization.md) meets the figures through the CLI;
 * the default says which rule it took; bad values are usage errors. */
static void test_cli_physiology(void **state)
{
    (void)state;
    char args[2400], dir[600], path[700];
    snprintf(dir, sizeof dir, "%s/so-cli-os2", tlbf_test_tmpdir());
    snprintf(args, sizeof args, "so %s %s --lowpass 6 --physiology opensim2 --out %s",
             tlbf_test_data(ARM26), tlbf_test_data(IK_MOTION), dir);
    int status;
    char *err = NULL, *out = run_cli(args, &status, &err);
    assert_int_equal(status, 0);
    assert_non_null(strstr(out, "(sphere, exponent 2, physiology opensim2)"));
    assert_null(strstr(err, "force per unit activation is")); /* asked: no note */
    free(out);
    free(err);
    const char *kind[2] = {"activation", "force"};
    const double limit[2] = {0.01, 2.0};
    for (int t = 0; t < 2; ++t) {
        snprintf(path, sizeof path, "%s/arm26_StaticOptimization_%s.sto", dir, kind[t]);
        tlbf_table ours = read_table(path);
        snprintf(path, sizeof path, SO_REF "PhysiologicalResults/arm26_StaticOptimization_%s.sto",
                 kind[t]);
        tlbf_table ref = read_table(tlbf_test_data(path));
        for (int c = 0; c < ours.n_cols; ++c) {
            double rms, worst, tw = 0.0;
            column_rms(&ours, &ref, c, &rms, &worst, &tw);
            assert_below(rms, limit[t]);
        }
        tlbf_table_free(&ours);
        tlbf_table_free(&ref);
    }
    snprintf(args, sizeof args, "so %s %s --lowpass 6 --to 0.02 --out %s", tlbf_test_data(ARM26),
             tlbf_test_data(IK_MOTION), dir);
    out = run_cli(args, &status, &err);
    assert_int_equal(status, 0);
    assert_non_null(strstr(err, "tlbf: note: "));
    assert_non_null(strstr(err, "arm26.osim: an OpenSim 4 document (version 40000): static "
                                "optimization's force per unit activation is OpenSim 4's "
                                "rigid-tendon active fibre force (--physiology opensim2 gives "
                                "OpenSim 2's)\n"));
    free(out);
    free(err);
    snprintf(args, sizeof args, "so %s %s --physiology opensim3 --out %s", tlbf_test_data(ARM26),
             tlbf_test_data(IK_MOTION), dir);
    out = run_cli(args, &status, &err);
    assert_int_equal(status, 2);
    assert_string_equal(err,
                        "tlbf: error: so: --physiology is 'opensim2' or 'opensim4', not "
                        "'opensim3'\n");
    free(out);
    free(err);
    snprintf(args, sizeof args, "so %s %s --physiology opensim4 --no-physiology --out %s",
             tlbf_test_data(ARM26), tlbf_test_data(IK_MOTION), dir);
    out = run_cli(args, &status, &err);
    assert_int_equal(status, 2);
    assert_string_equal(err,
                        "tlbf: error: so: --physiology opensim4 and --no-physiology exclude each "
                        "other\n");
    free(out);
    free(err);
}

/* A motion without r_elbow_flex: the message names it and its muscles. */
static void test_cli_missing_coordinate(void **state)
{
    (void)state;
    tlbf_table ik = read_table(tlbf_test_data(IK_MOTION));
    char mpath[600], args[2400];
    snprintf(mpath, sizeof mpath, "%s/shoulder_only.mot", tlbf_test_tmpdir());
    FILE *fp = fopen(mpath, "w");
    assert_non_null(fp);
    fprintf(fp,
            "shoulder only\nversion=1\nnRows=%d\nnColumns=2\ninDegrees=yes\nendheader\n"
            "time\tr_shoulder_elev\n",
            ik.n_rows);
    for (int k = 0; k < ik.n_rows; ++k)
        fprintf(fp, "%.8f\t%.8f\n", ik.time[k], ik.data[(size_t)k * ik.n_cols]);
    fclose(fp);
    snprintf(args, sizeof args, "so %s %s --out %s/so-missing", tlbf_test_data(ARM26), mpath,
             tlbf_test_tmpdir());
    int status;
    char *err = NULL, *out = run_cli(args, &status, &err);
    assert_int_equal(status, 1);
    assert_non_null(strstr(err, "tlbf: error: "));
    assert_non_null(strstr(err,
                           "shoulder_only.mot: the motion has no column for coordinate "
                           "'r_elbow_flex', which muscles"));
    assert_non_null(strstr(err, "'BRA'"));
    assert_non_null(strstr(err, "'TRIlat'"));
    free(out);
    free(err);
    tlbf_table_free(&ik);
}

static int count_rows(const char *path)
{
    tlbf_table t = read_table(path);
    int n = t.n_rows;
    tlbf_table_free(&t);
    return n;
}

/* The tutorial motion ten times faster: the elbow needs 100 times the
 * moment. Every frame is still written, the unmet ones are named with
 * their residual, the exit status is 1; with the CMC tutorial's reserves
 * the same run meets every frame. */
static void test_cli_unmet_frames(void **state)
{
    (void)state;
    tlbf_table ik = read_table(tlbf_test_data(IK_MOTION));
    char mpath[600], args[2400], dir[600], path[700];
    snprintf(mpath, sizeof mpath, "%s/fast.mot", tlbf_test_tmpdir());
    FILE *fp = fopen(mpath, "w");
    assert_non_null(fp);
    fprintf(fp,
            "fast\nversion=1\nnRows=%d\nnColumns=3\ninDegrees=yes\nendheader\n"
            "time\tr_shoulder_elev\tr_elbow_flex\n",
            ik.n_rows);
    for (int k = 0; k < ik.n_rows; ++k)
        fprintf(fp, "%.10f\t%.8f\t%.8f\n", 0.1 * ik.time[k], ik.data[(size_t)k * ik.n_cols],
                ik.data[(size_t)k * ik.n_cols + 1]);
    fclose(fp);
    snprintf(dir, sizeof dir, "%s/so-fast", tlbf_test_tmpdir());
    snprintf(args, sizeof args, "so %s %s --out %s", tlbf_test_data(ARM26), mpath, dir);
    int status;
    char *err = NULL, *out = run_cli(args, &status, &err);
    assert_int_equal(status, 1);
    assert_non_null(strstr(err, "the actuators cannot meet the demand: residual"));
    assert_non_null(strstr(err,
                           "tlbf: error: so: the actuators cannot meet the inverse-dynamics "
                           "forces at"));
    assert_non_null(strstr(err, "of 121 frames (worst residual"));
    snprintf(path, sizeof path, "%s/arm26_StaticOptimization_activation.sto", dir);
    assert_int_equal(count_rows(path), 121);
    snprintf(path, sizeof path, "%s/arm26_StaticOptimization_force.sto", dir);
    assert_int_equal(count_rows(path), 121);
    free(out);
    free(err);
    snprintf(args, sizeof args, "so %s %s --out %s --reserves %s", tlbf_test_data(ARM26), mpath,
             dir, tlbf_test_data(REF "ComputedMuscleControl/arm26_Reserve_Actuators.xml"));
    out = run_cli(args, &status, &err);
    assert_int_equal(status, 0);
    assert_non_null(strstr(out, "6 muscles + 2 reserves x 121 frames"));
    snprintf(path, sizeof path, "%s/arm26_StaticOptimization_activation.sto", dir);
    tlbf_table a = read_table(path);
    assert_int_equal(a.n_cols, 8);
    assert_string_equal(a.labels[7], "r_elbow_flex_reserve");
    tlbf_table_free(&a);
    free(out);
    free(err);
    tlbf_table_free(&ik);
}

/* ------------------------------------------------- data-free checks */

static int stop_at_ten(void *user, const tlbf_so_frame *fr, tlbf_error *err)
{
    (void)user;
    if (fr->index == 10) return tlbf_error_set(err, TLBF_EIO, "disk full (test)");
    return 0;
}

/* Option errors by their messages; a run its callback stops returns the
 * callback's error after the frames before it. */
static void test_options_and_stop(void **state)
{
    (void)state;
    model m;
    model_open(&m, tlbf_test_source(SHOULDER), "constrained");
    tlbf_table motion;
    shoulder_motion(&m, 21, &motion);
    tlbf_so_reserves res;
    tlbf_so_reserve items[3];
    forearm_reserves(&m, &res, items);
    tlbf_so_options o;
    tlbf_so_options_default(&o);
    o.reserves = &res;
    tlbf_error err;
    tlbf_error_clear(&err);
    o.exponent = 3.0;
    assert_int_equal(tlbf_so_run(m.sys, &motion, &o, NULL, NULL, NULL, NULL, &err), TLBF_EINVAL);
    assert_string_equal(err.message,
                        "static optimization: activation exponent 3 is not a QP: "
                        "the sphere solver takes exponent 2 only; use ipopt");
    o.exponent = 2.0;
    o.t_from = 5.0;
    o.t_to = 6.0;
    assert_int_equal(tlbf_so_run(m.sys, &motion, &o, NULL, NULL, NULL, NULL, &err), TLBF_EINVAL);
    assert_non_null(strstr(err.message, "no frame between --from 5 and --to 6"));
    o.t_from = -INFINITY;
    o.t_to = INFINITY;
    tlbf_so_summary sum;
    assert_int_equal(tlbf_so_run(m.sys, &motion, &o, stop_at_ten, NULL, &sum, NULL, &err),
                     TLBF_EIO);
    assert_string_equal(err.message, "disk full (test)");
    assert_int_equal(sum.n_frames, 11);
    tlbf_table_free(&motion);
    model_close(&m);
}

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

/* Reserve files: a coordinate the model lacks, a bad number, another
 * actuator class; each message names the file, its line and the actuator. */
static void test_reserves_errors(void **state)
{
    (void)state;
    model m;
    model_open(&m, tlbf_test_source(SHOULDER), "constrained");
    char path[600];
    snprintf(path, sizeof path, "%s/reserves.xml", tlbf_test_tmpdir());
    tlbf_so_reserves res;
    tlbf_error err;
    tlbf_error_clear(&err);
    const char *head = "<?xml version=\"1.0\"?>\n<OpenSimDocument Version=\"30000\">\n"
                       "<ForceSet name=\"r\">\n<objects>\n";
    const char *tail = "</objects>\n</ForceSet>\n</OpenSimDocument>\n";
    char text[2000];
    snprintf(text, sizeof text,
             "%s<CoordinateActuator name=\"elbow_reserve\">\n<coordinate>elbow_flexion"
             "</coordinate>\n<optimal_force> 10 </optimal_force>\n<min_control> -infinity "
             "</min_control>\n</CoordinateActuator>\n%s",
             head, tail);
    write_text(path, text);
    OK(tlbf_so_reserves_read(path, m.sys, &res, &err));
    assert_int_equal(res.count, 1);
    assert_string_equal(res.items[0].name, "elbow_reserve");
    assert_int_equal(res.items[0].coordinate, tlbf_system_find_coordinate(m.sys, "elbow_flexion"));
    assert_true(res.items[0].optimal_force == 10.0);
    assert_true(res.items[0].min_control == -INFINITY && res.items[0].max_control == INFINITY);
    tlbf_so_reserves_free(&res);

    snprintf(text, sizeof text,
             "%s<CoordinateActuator name=\"knee_reserve\">\n<coordinate>knee_angle</coordinate>"
             "\n</CoordinateActuator>\n%s",
             head, tail);
    write_text(path, text);
    assert_int_equal(tlbf_so_reserves_read(path, m.sys, &res, &err), TLBF_EINVAL);
    char want[800];
    snprintf(want, sizeof want,
             "%s:5: reserve actuator 'knee_reserve': the model has no unlocked coordinate "
             "'knee_angle'",
             path);
    assert_string_equal(err.message, want);

    snprintf(text, sizeof text,
             "%s<CoordinateActuator name=\"e\">\n<coordinate>elbow_flexion</coordinate>\n"
             "<optimal_force>ten</optimal_force>\n</CoordinateActuator>\n%s",
             head, tail);
    write_text(path, text);
    assert_int_equal(tlbf_so_reserves_read(path, m.sys, &res, &err), TLBF_EPARSE);
    snprintf(want, sizeof want, "%s:5: reserve actuator 'e': <optimal_force> 'ten' is not a number",
             path);
    assert_string_equal(err.message, want);

    snprintf(text, sizeof text, "%s<PointActuator name=\"push\">\n</PointActuator>\n%s", head,
             tail);
    write_text(path, text);
    assert_int_equal(tlbf_so_reserves_read(path, m.sys, &res, &err), TLBF_EUNSUPPORTED);
    snprintf(want, sizeof want,
             "%s:5: actuator 'push' is a PointActuator; static optimization takes "
             "CoordinateActuator reserves only",
             path);
    assert_string_equal(err.message, want);

    write_text(path, "<?xml version=\"1.0\"?>\n<ForceSet>\n<objects>\n</ForceSet>\n");
    assert_int_equal(tlbf_so_reserves_read(path, m.sys, &res, &err), TLBF_EPARSE);
    snprintf(want, sizeof want, "%s:5: not a readable XML file: Premature end of data", path);
    if (strncmp(err.message, want, strlen(want))) fail_msg("%s", err.message);
    assert_null(strchr(err.message, '\n'));
    model_close(&m);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_shoulder_solvers_agree),
        cmocka_unit_test(test_options_and_stop),
        cmocka_unit_test(test_reserves_errors),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_arm26_nonphysiological),
        cmocka_unit_test(test_arm26_physiological),
        cmocka_unit_test(test_arm26_force_per_activation),
        cmocka_unit_test(test_physiology_rules),
        cmocka_unit_test(test_arm26_reference_forces_balance),
        cmocka_unit_test(test_legacy_header),
        cmocka_unit_test(test_arm26_solvers_agree),
        cmocka_unit_test(test_arm26_exponent_3),
        cmocka_unit_test(test_cli_arm26),
        cmocka_unit_test(test_cli_physiology),
        cmocka_unit_test(test_cli_missing_coordinate),
        cmocka_unit_test(test_cli_unmet_frames),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, NULL, NULL);
}
