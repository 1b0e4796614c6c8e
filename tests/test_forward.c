/* test_forward.c - forward simulation with muscles (docs/forward.md): the
 * bridge's auxiliary states against closed forms, the controls reader
 * against OpenSim's ControlLinear rules, and (reference group) OpenSim's
 * published arm26 forward run, bad input and kept results. */
#include "tlbf_test_util.h"

#include "test_bridge_models.h"
#include "tlbf_analysis.h"
#include "tlbf_io.h"
#include "tlbf_simbody.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ------------------------------------------------ auxiliary states */

static tlbf_sb_model *pendulum(tlbf_error *err)
{
    const double grav[3] = {0, -9.81, 0}, com[3] = {0, -0.5, 0}, I0[6] = {0, 0, 0, 0, 0, 0};
    tlbf_sb_builder *b = NULL;
    if (tlbf_sb_builder_create(grav, &b, err)) return NULL;
    tlbf_sb_joint j = bm_joint(TLBF_SB_PIN, bm_identity(), bm_identity());
    int body, q0;
    if (tlbf_sb_add_body(b, "bob", 1.0, com, I0, 0, &j, &body, &q0, err)) {
        tlbf_sb_builder_free(b);
        return NULL;
    }
    tlbf_sb_model *m = NULL;
    return tlbf_sb_build(b, &m, err) ? NULL : m;
}

#define DECAY 3.0  /* z0' = -DECAY z0 */
#define TORQUE 2.0 /* the pendulum is driven by -TORQUE z0 */

/* z0 decays, z1 integrates the speed, and z0 drives the pendulum. */
static int aux_fn(void *user, const tlbf_sb_model *m, tlbf_sb_state *view, const double *z,
                  double *tau, double *zdot)
{
    (void)user;
    double u;
    tlbf_sb_get_u(m, view, &u);
    zdot[0] = -DECAY * z[0];
    zdot[1] = u;
    tau[0] = -TORQUE * z[0];
    return 0;
}

/* The same torque from the closed form of z0, as a plain force. */
static int closed_form_fn(void *user, const tlbf_sb_model *m, tlbf_sb_state *view, double *tau)
{
    (void)user;
    tau[0] = -TORQUE * exp(-DECAY * tlbf_sb_get_time(m, view));
    return 0;
}

static void test_aux_states_closed_form(void **state)
{
    (void)state;
    tlbf_error err;
    tlbf_sb_model *m = pendulum(&err);
    assert_non_null(m);
    tlbf_sb_state *s = NULL, *s2 = NULL;
    assert_int_equal(tlbf_sb_state_create(m, &s, &err), 0);
    assert_int_equal(tlbf_sb_state_create(m, &s2, &err), 0);
    const double q0 = 0.3, z0[2] = {1.0, 0.0};
    assert_int_equal(tlbf_sb_set_q(m, s, &q0, &err), 0);
    assert_int_equal(tlbf_sb_set_q(m, s2, &q0, &err), 0);
    tlbf_sb_integrator_options o = {1e-10, 0, 0};
    tlbf_sb_integrator *it = NULL, *ref = NULL;
    assert_int_equal(tlbf_sb_integrator_create_aux(m, s, &o, 2, z0, aux_fn, NULL, &it, &err), 0);
    assert_int_equal(tlbf_sb_integrator_create(m, s2, &o, closed_form_fn, NULL, &ref, &err), 0);
    double worst_z0 = 0, worst_z1 = 0, worst_q = 0;
    for (int k = 1; k <= 20; ++k) {
        const double t = 0.05 * k;
        assert_int_equal(tlbf_sb_integrator_step_to(it, t, &err), 0);
        assert_int_equal(tlbf_sb_integrator_step_to(ref, t, &err), 0);
        double z[2], q, qr;
        assert_int_equal(tlbf_sb_integrator_get_z(it, z, &err), 0);
        tlbf_sb_get_q(m, s, &q);
        tlbf_sb_get_q(m, s2, &qr);
        worst_z0 = fmax(worst_z0, fabs(z[0] - exp(-DECAY * t)));
        worst_z1 = fmax(worst_z1, fabs(z[1] - (q - q0))); /* z1 = integral of u = q - q0 */
        worst_q = fmax(worst_q, fabs(q - qr));
    }
    print_message("aux states: |z0 - e^-kt| %.2e, |z1 - (q - q0)| %.2e, |q - q_closed| %.2e\n",
                  worst_z0, worst_z1, worst_q);
    assert_below(worst_z0, 1e-8);
    assert_below(worst_z1, 1e-8);
    assert_below(worst_q, 1e-8);
    tlbf_sb_integrator_free(it);
    tlbf_sb_integrator_free(ref);
    /* the state handed back carries z; a plain integrator from it still runs */
    assert_int_equal(tlbf_sb_integrator_create(m, s, &o, NULL, NULL, &ref, &err), 0);
    assert_int_equal(tlbf_sb_integrator_step_to(ref, 1.1, &err), 0);
    tlbf_sb_integrator_free(ref);
    tlbf_sb_state_free(s);
    tlbf_sb_state_free(s2);
    tlbf_sb_model_free(m);
}

static int bad_rate_fn(void *user, const tlbf_sb_model *m, tlbf_sb_state *view, const double *z,
                       double *tau, double *zdot)
{
    (void)user;
    (void)tau;
    (void)z;
    zdot[0] = tlbf_sb_get_time(m, view) > 0.1 ? NAN : 1.0;
    return 0;
}

static void test_aux_states_errors(void **state)
{
    (void)state;
    tlbf_error err;
    tlbf_sb_model *m = pendulum(&err);
    tlbf_sb_state *s = NULL;
    assert_int_equal(tlbf_sb_state_create(m, &s, &err), 0);
    tlbf_sb_integrator *it = NULL;
    const double z0[1] = {0.0};
    assert_int_equal(tlbf_sb_integrator_create_aux(m, s, NULL, 0, z0, bad_rate_fn, NULL, &it, &err),
                     TLBF_EINVAL);
    assert_non_null(strstr(err.message, "needs n_z >= 1 (got 0)"));
    assert_null(it);
    assert_int_equal(tlbf_sb_integrator_create_aux(m, s, NULL, 1, z0, bad_rate_fn, NULL, &it, &err),
                     0);
    assert_int_equal(tlbf_sb_integrator_step_to(it, 1.0, &err), TLBF_ENUMERIC);
    assert_non_null(strstr(err.message, "force callback returned"));
    tlbf_sb_integrator_free(it);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

/* ------------------------------------------------------ controls */

static const char *write_file(const char *name, const char *text)
{
    static char path[4096];
    snprintf(path, sizeof path, "%s/%s", tlbf_test_tmpdir(), name);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    return path;
}

static const char *controls_xml(const char *extra_a, const char *third_time)
{
    static char text[4096];
    snprintf(text, sizeof text,
             "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
             "<OpenSimDocument Version=\"20302\">\n"
             "<ControlSet name=\"c\"><objects>\n"
             "<ControlLinear name=\"A.excitation\">%s\n"
             "<x_nodes>\n"
             "<ControlLinearNode><t>0</t><value>0.1</value></ControlLinearNode>\n"
             "<ControlLinearNode><t>0.5</t><value>0.3</value></ControlLinearNode>\n"
             "<ControlLinearNode><t>%s</t><value>0.2</value></ControlLinearNode>\n"
             "</x_nodes></ControlLinear>\n"
             "<ControlLinear name=\"B\"><use_steps>true</use_steps><x_nodes>\n"
             "<ControlLinearNode><t>0</t><value>1</value></ControlLinearNode>\n"
             "<ControlLinearNode><t>1</t><value>2</value></ControlLinearNode>\n"
             "</x_nodes></ControlLinear>\n"
             "</objects></ControlSet></OpenSimDocument>\n",
             extra_a, third_time);
    return text;
}

static void test_controls_xml(void **state)
{
    (void)state;
    tlbf_error err;
    tlbf_controls c;
    const char *path = write_file("c.xml", controls_xml("", "1"));
    assert_int_equal(tlbf_controls_read(path, &c, &err), 0);
    assert_int_equal(c.n, 2);
    assert_int_equal(tlbf_controls_find(&c, "A"), 0); /* ".excitation" dropped */
    assert_int_equal(tlbf_controls_find(&c, "B"), 1);
    /* ControlLinear: linear between nodes, the node's value at a node, and
     * extrapolated from the end nodes by default */
    assert_near(tlbf_controls_value(&c, 0, 0.25), 0.2, 1e-15);
    assert_near(tlbf_controls_value(&c, 0, 0.5), 0.3, 1e-15);
    assert_near(tlbf_controls_value(&c, 0, 0.75), 0.25, 1e-15);
    assert_near(tlbf_controls_value(&c, 0, -0.5), 0.1 - 0.5 * 0.4, 1e-15);
    assert_near(tlbf_controls_value(&c, 0, 1.5), 0.2 - 0.5 * 0.2, 1e-15);
    /* use_steps: the next node's value between nodes */
    assert_near(tlbf_controls_value(&c, 1, 0.4), 2.0, 0);
    assert_near(tlbf_controls_value(&c, 1, 0.0), 1.0, 0);
    tlbf_controls_free(&c);
    /* extrapolate false: the end values are held */
    path = write_file("c2.xml", controls_xml("<extrapolate>false</extrapolate>", "1"));
    assert_int_equal(tlbf_controls_read(path, &c, &err), 0);
    assert_near(tlbf_controls_value(&c, 0, -0.5), 0.1, 0);
    assert_near(tlbf_controls_value(&c, 0, 1.5), 0.2, 0);
    tlbf_controls_free(&c);
}

static void test_controls_errors(void **state)
{
    (void)state;
    tlbf_error err;
    tlbf_controls c;
    const char *path = write_file("bad.xml", controls_xml("", "0.4"));
    assert_int_equal(tlbf_controls_read(path, &c, &err), TLBF_EPARSE);
    char want[4200];
    snprintf(want, sizeof want,
             "%s:8: the node times of control 'A' must increase (0.4 follows 0.5)", path);
    assert_string_equal(err.message, want);
    path = write_file("num.xml",
                      "<ControlSet><ControlLinear name=\"A\"><x_nodes>"
                      "<ControlLinearNode><t>x</t><value>1</value></ControlLinearNode>"
                      "</x_nodes></ControlLinear></ControlSet>\n");
    assert_int_equal(tlbf_controls_read(path, &c, &err), TLBF_EPARSE);
    assert_non_null(strstr(err.message, ":1: node time 'x' is not a finite number"));
    snprintf(want, sizeof want, "%s/none.xml", tlbf_test_tmpdir());
    assert_int_equal(tlbf_controls_read(want, &c, &err), TLBF_EIO);
    assert_non_null(strstr(err.message, "none.xml: cannot open the controls file"));
    path = write_file("empty.xml", "<ControlSet/>\n");
    assert_int_equal(tlbf_controls_read(path, &c, &err), TLBF_EPARSE);
    assert_non_null(strstr(err.message, "no <ControlLinear> controls in this file"));
}

static void test_controls_storage(void **state)
{
    (void)state;
    tlbf_error err;
    tlbf_table t;
    const char *labels[2] = {"A.excitation", "B"};
    assert_int_equal(tlbf_table_init(&t, "controls", 2, labels, 0, &err), 0);
    const double r0[2] = {0.0, 1.0}, r1[2] = {1.0, 3.0};
    assert_int_equal(tlbf_table_append(&t, 0.0, r0, &err), 0);
    assert_int_equal(tlbf_table_append(&t, 2.0, r1, &err), 0);
    char path[4096];
    snprintf(path, sizeof path, "%s/controls.sto", tlbf_test_tmpdir());
    assert_int_equal(tlbf_table_write(path, &t, &err), 0);
    tlbf_table_free(&t);
    tlbf_controls c;
    assert_int_equal(tlbf_controls_read(path, &c, &err), 0);
    assert_int_equal(tlbf_controls_find(&c, "A"), 0);
    assert_near(tlbf_controls_value(&c, 0, 0.5), 0.25, 1e-15);
    assert_near(tlbf_controls_value(&c, 1, 1.0), 2.0, 1e-15);
    tlbf_controls_free(&c);
}

/* ------------------------------------------- arm26 against OpenSim */

#define FD "arm26/reference_results_opensim-models/ForwardDynamics/PhysiologicalResults/"

typedef struct arm26_run {
    tlbf_model_desc d;
    tlbf_system *sys;
    tlbf_controls controls;
    tlbf_table initial;
} arm26_run;

static void arm26_load(arm26_run *a)
{
    TLBF_REQUIRE_DATA(model, "arm26/arm26.osim");
    char controls[4096], states[4096];
    snprintf(controls, sizeof controls, "%s", tlbf_test_data(FD "arm26_controls.sto"));
    snprintf(states, sizeof states, "%s", tlbf_test_data(FD "arm26_states.sto"));
    tlbf_error err;
    tlbf_notes notes = {0, NULL};
    tlbf_osim_options oo = {0};
    assert_int_equal(tlbf_model_read_osim(model, &oo, &a->d, &notes, &err), 0);
    tlbf_notes_free(&notes);
    assert_int_equal(tlbf_system_build(&a->d, &a->sys, &err), 0);
    assert_int_equal(tlbf_controls_read(controls, &a->controls, &err), 0);
    assert_int_equal(tlbf_table_read(states, &a->initial, &err), 0);
}

static void arm26_free(arm26_run *a)
{
    tlbf_controls_free(&a->controls);
    tlbf_table_free(&a->initial);
    tlbf_system_free(a->sys);
    tlbf_model_desc_free(&a->d);
}

static const char *out_dir(const char *name)
{
    static char path[4096];
    snprintf(path, sizeof path, "%s/%s", tlbf_test_tmpdir(), name);
    return path;
}

/* RMS and worst of (ours - OpenSim) per column over OpenSim's rows, which
 * are our rows too (rows are written at the control nodes, OpenSim's
 * steps). */
static void compare_states(const tlbf_table *ours, const tlbf_table *ref, const char *label,
                           double scale, double *rms, double *worst, double *t_worst)
{
    int co = tlbf_table_find(ours, label), cr = tlbf_table_find(ref, label);
    assert_true(co >= 0 && cr >= 0);
    assert_int_equal(ours->n_rows, ref->n_rows);
    double s = 0;
    *worst = 0;
    for (int k = 0; k < ref->n_rows; ++k) {
        assert_near(ours->time[k], ref->time[k], 1e-8);
        double e = scale *
            (ours->data[(size_t)k * ours->n_cols + co] - ref->data[(size_t)k * ref->n_cols + cr]);
        s += e * e;
        if (fabs(e) > fabs(*worst)) *worst = e, *t_worst = ref->time[k];
    }
    *rms = sqrt(s / ref->n_rows);
}

static void test_arm26_opensim_forward(void **state)
{
    (void)state;
    arm26_run a;
    arm26_load(&a);
    tlbf_forward_options o;
    tlbf_forward_options_default(&o);
    o.dynamics = TLBF_MUSCLE_DYNAMICS_OPENSIM2;
    tlbf_forward_result res;
    tlbf_error err;
    const char *dir = out_dir("arm26_fd");
    assert_int_equal(tlbf_forward_run(a.sys, &a.controls, &a.initial, &o, dir, &res, NULL, &err),
                     0);
    tlbf_table ours;
    assert_int_equal(tlbf_table_read(res.states_path, &ours, &err), 0);
    const char *angles[2] = {"r_shoulder_elev", "r_elbow_flex"};
    for (int k = 0; k < 2; ++k) {
        double rms, worst, tw = 0;
        compare_states(&ours, &a.initial, angles[k], 180.0 / M_PI, &rms, &worst, &tw);
        print_message("%-16s RMS %.4f deg, worst %+.4f deg at t = %.4f s\n", angles[k], rms, worst,
                      tw);
        assert_below(rms, 0.5);
    }
    for (int i = 0; i < 6; ++i) {
        char label[64];
        const char *m = a.d.muscles[i].name;
        snprintf(label, sizeof label, "%s.activation", m);
        double rms, worst, tw = 0;
        compare_states(&ours, &a.initial, label, 1.0, &rms, &worst, &tw);
        print_message("%-20s RMS %.2e, worst %+.2e at t = %.4f s\n", label, rms, worst, tw);
        assert_below(rms, 0.01);
        /* the equilibrium fibre length at the start is OpenSim's own */
        snprintf(label, sizeof label, "%s.fiber_length", m);
        int co = tlbf_table_find(&ours, label), cr = tlbf_table_find(&a.initial, label);
        /* to OpenSim's own tolerance: it stops at 0.01 N of force imbalance,
         * a few micrometres on these fibres (4e3 N/m stiff at BIClong) */
        assert_near(ours.data[co], a.initial.data[cr], 1e-5);
    }
    assert_int_equal(ours.n_rows, res.rows);
    tlbf_table_free(&ours);
    arm26_free(&a);
}

/* Bad input: the exact code and message, via the library and the CLI. */
static void test_arm26_bad_input(void **state)
{
    (void)state;
    arm26_run a;
    arm26_load(&a);
    tlbf_forward_result res;
    tlbf_error err;
    /* a control naming no muscle of the model */
    char cpath[4096];
    snprintf(cpath, sizeof cpath, "%s",
             write_file("unknown.sto",
                        "controls\nversion=1\nnRows=2\nnColumns=3\n"
                        "inDegrees=no\nendheader\n"
                        "time\tBIClong\tDELT1\n0\t0.1\t0.1\n1\t0.2\t0.2\n"));
    tlbf_controls bad;
    assert_int_equal(tlbf_controls_read(cpath, &bad, &err), 0);
    assert_int_equal(
        tlbf_forward_run(a.sys, &bad, &a.initial, NULL, out_dir("u"), &res, NULL, &err),
        TLBF_EINVAL);
    char want[8192];
    snprintf(want, sizeof want,
             "%s: control 'DELT1' names no muscle of model 'arm26' (its muscles: TRIlong, TRIlat, "
             "TRImed, BIClong, BICshort, BRA)",
             cpath);
    assert_string_equal(err.message, want);
    tlbf_controls_free(&bad);
    /* initial states of another model */
    char spath[4096];
    snprintf(spath, sizeof spath, "%s",
             write_file("other.sto",
                        "s\nversion=1\nnRows=1\nnColumns=4\ninDegrees=no\n"
                        "endheader\ntime\tshoulder_elv\tshoulder_elv_u\t"
                        "DELT1.activation\n0\t0.1\t0\t0.1\n"));
    tlbf_table other;
    assert_int_equal(tlbf_table_read(spath, &other, &err), 0);
    tlbf_forward_options o;
    tlbf_forward_options_default(&o);
    o.states_source = spath;
    assert_int_equal(
        tlbf_forward_run(a.sys, &a.controls, &other, &o, out_dir("w"), &res, NULL, &err),
        TLBF_EINVAL);
    snprintf(want, sizeof want,
             "%s: 3 of its 3 columns name no state of model 'arm26': 'shoulder_elv', "
             "'shoulder_elv_u', 'DELT1.activation' (the initial states of another model?)",
             spath);
    assert_string_equal(err.message, want);
    tlbf_table_free(&other);
    /* an output folder that cannot be made: a file is in the way */
    char file[4096];
    snprintf(file, sizeof file, "%s", write_file("a_file", "x\n"));
    assert_int_equal(tlbf_forward_run(a.sys, &a.controls, &a.initial, NULL, file, &res, NULL, &err),
                     TLBF_EIO);
    snprintf(want, sizeof want, "%s: is not a directory: cannot write results there", file);
    assert_string_equal(err.message, want);
    /* the CLI: exit status 1 and the message on stderr */
    char args[20000], *out = NULL, *errout = NULL;
    snprintf(args, sizeof args, "forward '%s' --controls '%s' --initial-states '%s' --out '%s'",
             tlbf_test_data("arm26/arm26.osim"), cpath, tlbf_test_data(FD "arm26_states.sto"),
             out_dir("cli_u"));
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &errout), 1);
    assert_non_null(strstr(errout, "tlbf: error: "));
    assert_non_null(strstr(errout, "control 'DELT1' names no muscle of model 'arm26'"));
    free(out);
    free(errout);
    /* the CLI with the other model's states, and with the file in the way */
    snprintf(args, sizeof args, "forward '%s' --controls '%s' --initial-states '%s' --out '%s'",
             tlbf_test_data("arm26/arm26.osim"), tlbf_test_data(FD "arm26_controls.sto"), spath,
             out_dir("cli_w"));
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &errout), 1);
    assert_non_null(strstr(errout, "tlbf: error: "));
    assert_non_null(strstr(errout, "3 of its 3 columns name no state of model 'arm26'"));
    free(out);
    free(errout);
    snprintf(args, sizeof args, "forward '%s' --controls '%s' --initial-states '%s' --out '%s'",
             tlbf_test_data("arm26/arm26.osim"), tlbf_test_data(FD "arm26_controls.sto"),
             tlbf_test_data(FD "arm26_states.sto"), file);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &errout), 1);
    assert_non_null(strstr(errout, "is not a directory: cannot write results there"));
    free(out);
    free(errout);
    arm26_free(&a);
}

/* A run that stops (here at a row limit) keeps the rows it wrote, in files
 * that read back; the CLI says where they are. */
static void test_arm26_results_kept(void **state)
{
    (void)state;
    char args[20000], *out = NULL, *errout = NULL;
    const char *dir = out_dir("kept");
    snprintf(args, sizeof args,
             "forward '%s' --controls '%s' --initial-states '%s' --out '%s' --max-rows 5 "
             "--muscle-dynamics opensim2",
             tlbf_test_data("arm26/arm26.osim"), tlbf_test_data(FD "arm26_controls.sto"),
             tlbf_test_data(FD "arm26_states.sto"), dir);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &errout), 1);
    assert_non_null(strstr(errout,
                           "tlbf: error: forward simulation: the row limit of 5 rows was "
                           "reached at t = 0.0103789 s"));
    assert_non_null(strstr(errout, "the 5 rows up to t = 0.0103789 s are kept in"));
    free(out);
    free(errout);
    char path[4200];
    snprintf(path, sizeof path, "%s/arm26_states.sto", dir);
    tlbf_table t, ref;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(path, &t, &err), 0);
    assert_int_equal(tlbf_table_read(tlbf_test_data(FD "arm26_states.sto"), &ref, &err), 0);
    assert_int_equal(t.n_rows, 5);
    /* what was kept is the run itself: the elbow against OpenSim's */
    int co = tlbf_table_find(&t, "r_elbow_flex"), cr = tlbf_table_find(&ref, "r_elbow_flex");
    assert_near(t.data[4 * t.n_cols + co], ref.data[4 * ref.n_cols + cr], 1e-4);
    tlbf_table_free(&t);
    tlbf_table_free(&ref);
}

/* Last row of a run's states file. */
static void last_row(const char *path, int n_cols, double *row)
{
    tlbf_table t;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(path, &t, &err), 0);
    assert_int_equal(t.n_cols, n_cols);
    memcpy(row, t.data + (size_t)(t.n_rows - 1) * t.n_cols, (size_t)n_cols * sizeof *row);
    tlbf_table_free(&t);
}

/* The default muscle dynamics follow the model file's version, with a note:
 * OpenSim 4's muscle for arm26.osim (version 40000), OpenSim 2's (the same
 * run as asking for it) when the file says OpenSim 2.3 (20302). */
static void test_arm26_dynamics_default(void **state)
{
    (void)state;
    arm26_run a;
    arm26_load(&a);
    tlbf_forward_options o;
    tlbf_forward_options_default(&o);
    assert_int_equal((int)o.dynamics, TLBF_MUSCLE_DYNAMICS_AUTO);
    o.t_end = 0.05;
    tlbf_forward_result res;
    tlbf_error err;
    tlbf_notes notes = {0, NULL};
    char want[8192];
    const char *src = a.d.source;
    assert_int_equal(
        tlbf_forward_run(a.sys, &a.controls, &a.initial, &o, out_dir("auto4"), &res, &notes, &err),
        0);
    assert_int_equal((int)res.dynamics, TLBF_MUSCLE_DYNAMICS_MODEL);
    assert_true(notes.count >= 1);
    snprintf(want, sizeof want,
             "%s: an OpenSim 4 document (version 40000): the muscles follow the muscle model "
             "(OpenSim 4's); --muscle-dynamics opensim2 gives OpenSim 2's Thelen2003Muscle",
             src);
    assert_string_equal(notes.lines[0], want);
    tlbf_notes_free(&notes);
    /* the same description, its file version OpenSim 2.3's */
    for (int k = 0; k < a.d.n_metadata; ++k)
        if (strcmp(a.d.metadata_keys[k], "opensim_document_version") == 0) {
            free(a.d.metadata_values[k]);
            a.d.metadata_values[k] = tlbf_strdup("20302");
        }
    tlbf_system_free(a.sys);
    assert_int_equal(tlbf_system_build(&a.d, &a.sys, &err), 0);
    assert_int_equal(
        tlbf_forward_run(a.sys, &a.controls, &a.initial, &o, out_dir("auto2"), &res, &notes, &err),
        0);
    assert_int_equal((int)res.dynamics, TLBF_MUSCLE_DYNAMICS_OPENSIM2);
    snprintf(want, sizeof want,
             "%s: an OpenSim 2 document (version 20302): the muscles follow OpenSim 2's "
             "Thelen2003Muscle; --muscle-dynamics model gives the muscle model's",
             src);
    assert_string_equal(notes.lines[0], want);
    tlbf_notes_free(&notes);
    double auto_row[64], asked_row[64];
    const int nc = 4 + 2 * 6;
    last_row(res.states_path, nc, auto_row);
    o.dynamics = TLBF_MUSCLE_DYNAMICS_OPENSIM2;
    assert_int_equal(
        tlbf_forward_run(a.sys, &a.controls, &a.initial, &o, out_dir("asked2"), &res, NULL, &err),
        0);
    last_row(res.states_path, nc, asked_row);
    for (int c = 0; c < nc; ++c)
        assert_near(auto_row[c], asked_row[c], 0.0);
    arm26_free(&a);
}

/* OpenSim 4's state paths name the same states as the older names. */
static void test_arm26_opensim4_state_names(void **state)
{
    (void)state;
    arm26_run a;
    arm26_load(&a);
    const tlbf_table *ref = &a.initial;
    char **labels = calloc((size_t)ref->n_cols, sizeof *labels);
    assert_non_null(labels);
    for (int c = 0; c < ref->n_cols; ++c) {
        char buf[256];
        const char *l = ref->labels[c], *dot = strchr(l, '.');
        size_t n = strlen(l);
        if (dot)
            snprintf(buf, sizeof buf, "/forceset/%.*s/%s", (int)(dot - l), l, dot + 1);
        else if (n > 2 && strcmp(l + n - 2, "_u") == 0)
            snprintf(buf, sizeof buf, "/jointset/j/%.*s/speed", (int)(n - 2), l);
        else
            snprintf(buf, sizeof buf, "/jointset/j/%s/value", l);
        labels[c] = tlbf_strdup(buf);
    }
    tlbf_table t4;
    tlbf_error err;
    assert_int_equal(
        tlbf_table_init(&t4, "states", ref->n_cols, (const char *const *)labels, 0, &err), 0);
    assert_int_equal(tlbf_table_append(&t4, ref->time[0], ref->data, &err), 0);
    tlbf_forward_options o;
    tlbf_forward_options_default(&o);
    o.dynamics = TLBF_MUSCLE_DYNAMICS_OPENSIM2;
    o.t_end = 0.0011678;
    tlbf_forward_result r_old, r_new;
    tlbf_table a_old, a_new;
    assert_int_equal(
        tlbf_forward_run(a.sys, &a.controls, ref, &o, out_dir("old"), &r_old, NULL, &err), 0);
    assert_int_equal(
        tlbf_forward_run(a.sys, &a.controls, &t4, &o, out_dir("new"), &r_new, NULL, &err), 0);
    assert_int_equal(tlbf_table_read(r_old.states_path, &a_old, &err), 0);
    assert_int_equal(tlbf_table_read(r_new.states_path, &a_new, &err), 0);
    assert_int_equal(a_old.n_rows, 2);
    assert_int_equal(a_new.n_rows, 2);
    assert_memory_equal(a_old.data, a_new.data, 2 * (size_t)a_old.n_cols * sizeof(double));
    tlbf_table_free(&a_old);
    tlbf_table_free(&a_new);
    tlbf_table_free(&t4);
    for (int c = 0; c < ref->n_cols; ++c)
        free(labels[c]);
    free(labels);
    arm26_free(&a);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_aux_states_closed_form), cmocka_unit_test(test_aux_states_errors),
        cmocka_unit_test(test_controls_xml),           cmocka_unit_test(test_controls_errors),
        cmocka_unit_test(test_controls_storage),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_arm26_opensim_forward),
        cmocka_unit_test(test_arm26_bad_input),
        cmocka_unit_test(test_arm26_results_kept),
        cmocka_unit_test(test_arm26_opensim4_state_names),
        cmocka_unit_test(test_arm26_dynamics_default),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, NULL, NULL);
}
