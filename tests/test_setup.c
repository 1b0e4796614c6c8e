/* test_setup.c - OpenSim tool setup files (tlbf_setup_read, docs/opensim-import.md
 * "Setup files"): the fields tlbf takes, file names resolved against the setup's
 * folder, and every refusal naming the file, line and element. The reference group
 * reads the arm26 tutorial's own setups. */
#include "tlbf_test_util.h"

#include "tlbf_io.h"
#include "tlbf_model.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *write_setup(const char *name, const char *text)
{
    static char path[4][1024];
    static int next;
    char *p = path[next++ % 4];
    snprintf(p, 1024, "%s/%s", tlbf_test_tmpdir(), name);
    FILE *f = fopen(p, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    return p;
}

/* the path of name in the folder of setup */
static void beside(const char *setup, const char *name, char *out, size_t size)
{
    const char *slash = strrchr(setup, '/');
    snprintf(out, size, "%.*s/%s", (int)(slash - setup), setup, name);
}

static void test_analyze_tool_fields(void **state)
{
    (void)state;
    const char *path =
        write_setup("so_setup.xml",
                    "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
                    "<OpenSimDocument Version=\"30000\">\n"
                    "  <AnalyzeTool name=\"arm\">\n"
                    "    <model_file> ../models/arm.osim </model_file>\n"
                    "    <force_set_files> reserves.xml  /abs/more.xml </force_set_files>\n"
                    "    <results_directory> out </results_directory>\n"
                    "    <initial_time> 0.25 </initial_time>\n"
                    "    <final_time> 0.75 </final_time>\n"
                    "    <AnalysisSet name=\"Analyses\"><objects>\n"
                    "      <StaticOptimization name=\"off\"><on> false </on>\n"
                    "        <activation_exponent> 3 </activation_exponent></StaticOptimization>\n"
                    "      <StaticOptimization name=\"so\"><on> true </on>\n"
                    "        <activation_exponent> 2.5 </activation_exponent>\n"
                    "        <use_muscle_physiology> false </use_muscle_physiology>\n"
                    "      </StaticOptimization>\n"
                    "    </objects></AnalysisSet>\n"
                    "    <coordinates_file> /data/walk.mot </coordinates_file>\n"
                    "    <speeds_file> </speeds_file>\n"
                    "    <lowpass_cutoff_frequency_for_coordinates> -1 "
                    "</lowpass_cutoff_frequency_for_coordinates>\n"
                    "  </AnalyzeTool>\n"
                    "</OpenSimDocument>\n");
    tlbf_setup s;
    tlbf_error err;
    assert_int_equal(tlbf_setup_read(path, &s, &err), TLBF_OK);
    assert_int_equal(s.tool, TLBF_SETUP_ANALYZE);
    assert_string_equal(s.tool_element, "AnalyzeTool");
    assert_int_equal(s.version, 30000);
    char want[1200];
    beside(path, "../models/arm.osim", want, sizeof want);
    assert_string_equal(s.model.path, want);
    assert_string_equal(s.model.element, "model_file");
    assert_int_equal(s.model.line, 4);
    assert_string_equal(s.coordinates.path, "/data/walk.mot"); /* absolute: kept */
    assert_int_equal(s.coordinates.line, 17);
    beside(path, "out", want, sizeof want);
    assert_string_equal(s.results_directory.path, want);
    assert_int_equal(s.n_force_sets, 2);
    beside(path, "reserves.xml", want, sizeof want);
    assert_string_equal(s.force_sets[0].path, want);
    assert_string_equal(s.force_sets[1].path, "/abs/more.xml");
    assert_string_equal(s.states.path, ""); /* absent */
    assert_int_equal(s.states.line, 0);
    assert_true(s.initial_time == 0.25 && s.final_time == 0.75);
    assert_true(s.lowpass_hz == -1.0); /* OpenSim's "no filter" */
    /* the first analysis that is on */
    assert_int_equal(s.has_static_optimization, 1);
    assert_true(s.activation_exponent == 2.5);
    assert_int_equal(s.use_muscle_physiology, 0);
    assert_int_equal(s.use_model_force_set, -1);
    assert_true(isnan(s.integrator_tolerance) && isnan(s.so_start_time));
    assert_int_equal(s.replace_force_set, -1);
}

static void test_forward_and_inverse_dynamics_tools(void **state)
{
    (void)state;
    const char *fwd = write_setup(
        "fwd_setup.xml",
        "<OpenSimDocument Version=\"40000\"><ForwardTool name=\"arm\">\n"
        "  <model_file>arm.osim</model_file>\n"
        "  <integrator_error_tolerance> 1e-6 </integrator_error_tolerance>\n"
        "  <solve_for_equilibrium_for_auxiliary_states> true "
        "</solve_for_equilibrium_for_auxiliary_states>\n"
        "  <ControllerSet name=\"Controllers\"><objects><ControlSetController name=\"c\">\n"
        "    <controls_file> ctl/arm_controls.xml </controls_file>\n"
        "  </ControlSetController></objects></ControllerSet>\n"
        "  <states_file> arm_states.sto </states_file>\n"
        "</ForwardTool></OpenSimDocument>\n");
    tlbf_setup s;
    tlbf_error err;
    assert_int_equal(tlbf_setup_read(fwd, &s, &err), TLBF_OK);
    assert_int_equal(s.tool, TLBF_SETUP_FORWARD);
    char want[1200];
    beside(fwd, "ctl/arm_controls.xml", want, sizeof want);
    assert_string_equal(s.controls.path, want);
    assert_int_equal(s.controls.line, 6);
    beside(fwd, "arm_states.sto", want, sizeof want);
    assert_string_equal(s.states.path, want);
    assert_true(s.integrator_tolerance == 1e-6);
    assert_int_equal(s.solve_for_equilibrium, 1);
    assert_int_equal(s.has_static_optimization, 0);
    assert_true(isnan(s.initial_time) && isnan(s.lowpass_hz));

    /* a bare tool element (no OpenSimDocument), InverseDynamicsTool's time_range */
    const char *id = write_setup("id_setup.xml",
                                 "<InverseDynamicsTool name=\"x\">\n"
                                 "  <coordinates_file>ik.mot</coordinates_file>\n"
                                 "  <time_range> 0.1 0.9 </time_range>\n"
                                 "  <lowpass_cutoff_frequency_for_coordinates> 6 "
                                 "</lowpass_cutoff_frequency_for_coordinates>\n"
                                 "</InverseDynamicsTool>\n");
    assert_int_equal(tlbf_setup_read(id, &s, &err), TLBF_OK);
    assert_int_equal(s.tool, TLBF_SETUP_INVERSE_DYNAMICS);
    assert_int_equal(s.version, 0);
    assert_true(s.initial_time == 0.1 && s.final_time == 0.9 && s.lowpass_hz == 6.0);
    assert_string_equal(s.model.path, "");
}

/* each refusal: its code, and a message with the file, the line and the element */
static void expect_refusal(const char *name, const char *text, int code, const char *const *parts)
{
    const char *path = write_setup(name, text);
    tlbf_setup s;
    tlbf_error err;
    assert_int_equal(tlbf_setup_read(path, &s, &err), code);
    assert_non_null(strstr(err.message, path));
    for (const char *const *p = parts; *p; ++p)
        if (!strstr(err.message, *p)) fail_msg("'%s' not in: %s", *p, err.message);
}

static void test_refusals_name_file_line_element(void **state)
{
    (void)state;
    expect_refusal(
        "bad_number.xml",
        "<OpenSimDocument Version=\"30000\">\n<AnalyzeTool name=\"a\">\n"
        "<AnalysisSet><objects><StaticOptimization name=\"so\">\n"
        "<activation_exponent> two </activation_exponent>\n"
        "</StaticOptimization></objects></AnalysisSet></AnalyzeTool></OpenSimDocument>\n",
        TLBF_EPARSE, (const char *const[]){":4:", "activation_exponent", "'two'", NULL});
    expect_refusal("bad_flag.xml",
                   "<ForwardTool>\n<solve_for_equilibrium_for_auxiliary_states> maybe "
                   "</solve_for_equilibrium_for_auxiliary_states>\n</ForwardTool>\n",
                   TLBF_EPARSE,
                   (const char *const[]){":2:", "solve_for_equilibrium_for_auxiliary_states",
                                         "'maybe' is not true or false", NULL});
    expect_refusal("cmc.xml",
                   "<OpenSimDocument Version=\"30000\">\n\n<CMCTool name=\"c\"/>\n"
                   "</OpenSimDocument>\n",
                   TLBF_EUNSUPPORTED, (const char *const[]){":3:", "<CMCTool>", NULL});
    expect_refusal("model.xml", "<OpenSimDocument Version=\"30000\"><Model/></OpenSimDocument>\n",
                   TLBF_EPARSE, (const char *const[]){"not an OpenSim setup file", NULL});
    expect_refusal("broken.xml", "<ForwardTool>\n<model_file>a.osim</model_file>\n<oops>\n",
                   TLBF_EPARSE, (const char *const[]){"malformed XML", NULL});
    expect_refusal("range.xml",
                   "<InverseDynamicsTool><time_range> 0 </time_range>"
                   "</InverseDynamicsTool>\n",
                   TLBF_EPARSE, (const char *const[]){"time_range", "needs 2 numbers", NULL});
    tlbf_setup s;
    tlbf_error err;
    assert_int_equal(tlbf_setup_read("/nonexistent/setup.xml", &s, &err), TLBF_EIO);
    assert_non_null(strstr(err.message, "/nonexistent/setup.xml"));
}

/* The arm26 tutorial's own setups, as shipped with OpenSim's results. */
static void test_arm26_tutorial_setups(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(so,
                      "arm26/reference_results_opensim-models/StaticOptimization/"
                      "arm26_Setup_StaticOptimization.xml");
    tlbf_setup s;
    tlbf_error err;
    assert_int_equal(tlbf_setup_read(so, &s, &err), TLBF_OK);
    assert_int_equal(s.tool, TLBF_SETUP_ANALYZE);
    assert_int_equal(s.version, 20302);
    assert_int_equal(s.has_static_optimization, 1);
    assert_true(s.lowpass_hz == 6.0 && s.activation_exponent == 2.0);
    assert_int_equal(s.use_muscle_physiology, 1);
    assert_true(s.initial_time == 0.0 && s.final_time == 1.0);
    char want[1200];
    beside(so, "arm26_InverseKinematics.mot", want, sizeof want);
    assert_string_equal(s.coordinates.path, want);
    beside(so, "PhysiologicalResults", want, sizeof want);
    assert_string_equal(s.results_directory.path, want);
    assert_int_equal(s.n_force_sets, 0);

    TLBF_REQUIRE_DATA(fwd,
                      "arm26/reference_results_opensim-models/ForwardDynamics/"
                      "arm26_Setup_Forward.xml");
    assert_int_equal(tlbf_setup_read(fwd, &s, &err), TLBF_OK);
    assert_int_equal(s.tool, TLBF_SETUP_FORWARD);
    beside(fwd,
           "../StaticOptimization/NonphysiologicalResults/arm26_StaticOptimization_controls.xml",
           want, sizeof want);
    assert_string_equal(s.controls.path, want);
    assert_true(s.integrator_tolerance == 1e-5);
    assert_int_equal(s.solve_for_equilibrium, 1);
}

/* the whole text of a file (malloc'd) */
#define SO_REF "arm26/reference_results_opensim-models/"

/* `tlbf so --setup` on the tutorial's setup gives, bit for bit, the run with the
 * setup's values on the command line, and OpenSim's frames (its first at
 * -2e-7 s, the last sample at or before initial_time 0). */
static void test_cli_so_setup_equals_command_line(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(model, "arm26/arm26.osim");
    TLBF_REQUIRE_DATA(motion, SO_REF "InverseKinematics/arm26_InverseKinematics.mot");
    TLBF_REQUIRE_DATA(setup, SO_REF "StaticOptimization/arm26_Setup_StaticOptimization.xml");
    TLBF_REQUIRE_DATA(ref,
                      SO_REF "StaticOptimization/PhysiologicalResults/"
                             "arm26_StaticOptimization_activation.sto");
    const char *dir = tlbf_test_tmpdir();
    char args[8192], *out = NULL, *errout = NULL;
    snprintf(args, sizeof args, "so '%s' '%s' --setup '%s' --out '%s/by_setup'", model, motion,
             setup, dir);
    assert_int_equal(tlbf_test_run_tlbf(args, &out, &errout), 0);
    assert_non_null(strstr(errout, "from the setup"));
    assert_non_null(strstr(errout, "--lowpass 6"));
    assert_non_null(strstr(errout, "--physiology opensim2 (the setup is an OpenSim 2 document"));
    free(out);
    free(errout);
    snprintf(args, sizeof args,
             "so '%s' '%s' --lowpass 6 --physiology opensim2 --from -1e-6 --to 1 --out "
             "'%s/by_hand'",
             model, motion, dir);
    assert_int_equal(tlbf_test_run_tlbf(args, NULL, NULL), 0);
    char a[4096], b[4096];
    snprintf(a, sizeof a, "%s/by_setup/arm26_StaticOptimization_activation.sto", dir);
    snprintf(b, sizeof b, "%s/by_hand/arm26_StaticOptimization_activation.sto", dir);
    tlbf_test_assert_same_file(a, b);
    tlbf_table mine, theirs;
    tlbf_error err;
    assert_int_equal(tlbf_table_read(a, &mine, &err), 0);
    assert_int_equal(tlbf_table_read(ref, &theirs, &err), 0);
    assert_int_equal(mine.n_rows, theirs.n_rows);
    assert_near(mine.time[0], theirs.time[0], 1e-9);
    assert_near(mine.time[mine.n_rows - 1], theirs.time[theirs.n_rows - 1], 1e-9);
    /* the setup's run is OpenSim's: every muscle within the 0.01 RMS */
    for (int c = 0; c < mine.n_cols; ++c) {
        int ct = tlbf_table_find(&theirs, mine.labels[c]);
        assert_true(ct >= 0);
        double ss = 0;
        for (int k = 0; k < mine.n_rows; ++k) {
            double d = mine.data[(size_t)k * mine.n_cols + c] -
                theirs.data[(size_t)k * theirs.n_cols + ct];
            ss += d * d;
        }
        assert_true(sqrt(ss / mine.n_rows) <= 0.01);
    }
    tlbf_table_free(&mine);
    tlbf_table_free(&theirs);

    /* the setup turned nonphysiological equals --no-physiology */
    char *text = tlbf_test_slurp(setup);
    assert_non_null(text);
    char *at = strstr(text, "<use_muscle_physiology> true");
    assert_non_null(at);
    memcpy(at, "<use_muscle_physiology>false", strlen("<use_muscle_physiology>false"));
    const char *copy = write_setup("so_nonphys.xml", text);
    free(text);
    snprintf(args, sizeof args, "so '%s' '%s' --setup '%s' --out '%s/np_setup'", model, motion,
             copy, dir);
    assert_int_equal(tlbf_test_run_tlbf(args, NULL, NULL), 0);
    snprintf(args, sizeof args,
             "so '%s' '%s' --lowpass 6 --no-physiology --from -1e-6 --out '%s/np_hand'", model,
             motion, dir);
    assert_int_equal(tlbf_test_run_tlbf(args, NULL, NULL), 0);
    snprintf(a, sizeof a, "%s/np_setup/arm26_StaticOptimization_force.sto", dir);
    snprintf(b, sizeof b, "%s/np_hand/arm26_StaticOptimization_force.sto", dir);
    tlbf_test_assert_same_file(a, b);
}

/* a file the setup names but that is not there, the wrong tool, no setup at all */
static void test_cli_setup_refusals(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(so_setup, SO_REF "StaticOptimization/arm26_Setup_StaticOptimization.xml");
    TLBF_REQUIRE_DATA(fwd_setup, SO_REF "ForwardDynamics/arm26_Setup_Forward.xml");
    TLBF_REQUIRE_DATA(model, "arm26/arm26.osim");
    char args[8192], *errout = NULL;
    snprintf(args, sizeof args, "so --setup '%s' --out '%s/x'", so_setup, tlbf_test_tmpdir());
    assert_int_equal(tlbf_test_run_tlbf(args, NULL, &errout), 1);
    assert_non_null(strstr(errout, "arm26_Setup_StaticOptimization.xml:5: <model_file> names"));
    assert_non_null(strstr(errout, "give MODEL on the command line"));
    free(errout);
    snprintf(args, sizeof args, "forward '%s' --setup '%s' --out '%s/f'", model, fwd_setup,
             tlbf_test_tmpdir());
    assert_int_equal(tlbf_test_run_tlbf(args, NULL, &errout), 1);
    assert_non_null(strstr(errout, "arm26_Setup_Forward.xml:48: <controls_file> names"));
    assert_non_null(strstr(errout, "give --controls on the command line"));
    free(errout);
    snprintf(args, sizeof args, "so '%s' x.mot --setup '%s' --out '%s/y'", model, fwd_setup,
             tlbf_test_tmpdir());
    assert_int_equal(tlbf_test_run_tlbf(args, NULL, &errout), 2);
    assert_non_null(strstr(errout, "is a <ForwardTool> setup; 'tlbf so' runs <AnalyzeTool>"));
    free(errout);
    assert_int_equal(tlbf_test_run_tlbf("so onlyone.osim --out z", NULL, &errout), 2);
    assert_non_null(strstr(errout, "expected MODEL and MOTION, or --setup FILE"));
    free(errout);
}

/* `tlbf forward --setup` on the tutorial's forward setup (the physiological run's
 * controls and first state given, as its setup names other files) over 0.05 s: the
 * run with the setup's values on the command line, bit for bit. */
static void test_cli_forward_setup(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(model, "arm26/arm26.osim");
    TLBF_REQUIRE_DATA(setup, SO_REF "ForwardDynamics/arm26_Setup_Forward.xml");
    TLBF_REQUIRE_DATA(controls, SO_REF "ForwardDynamics/PhysiologicalResults/arm26_controls.sto");
    TLBF_REQUIRE_DATA(states, SO_REF "ForwardDynamics/PhysiologicalResults/arm26_states.sto");
    const char *dir = tlbf_test_tmpdir();
    char args[8192], *errout = NULL;
    snprintf(args, sizeof args,
             "forward '%s' --setup '%s' --controls '%s' --initial-states '%s' --to 0.05 --out "
             "'%s/fw_setup'",
             model, setup, controls, states, dir);
    assert_int_equal(tlbf_test_run_tlbf(args, NULL, &errout), 0);
    assert_non_null(strstr(errout, "--muscle-dynamics opensim2 (the setup is an OpenSim 2"));
    assert_non_null(strstr(errout, "--accuracy 1e-05"));
    free(errout);
    snprintf(args, sizeof args,
             "forward '%s' --controls '%s' --initial-states '%s' --from 0 --to 0.05 --accuracy "
             "1e-5 --muscle-dynamics opensim2 --out '%s/fw_hand'",
             model, controls, states, dir);
    assert_int_equal(tlbf_test_run_tlbf(args, NULL, NULL), 0);
    char a[4096], b[4096];
    snprintf(a, sizeof a, "%s/fw_setup/arm26_states.sto", dir);
    snprintf(b, sizeof b, "%s/fw_hand/arm26_states.sto", dir);
    tlbf_test_assert_same_file(a, b);
}

/* `tlbf invdyn --setup` on the tutorial's inverse dynamics setup: the run with
 * --lowpass 6, bit for bit. */
static void test_cli_invdyn_setup(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(model, "arm26/arm26.osim");
    TLBF_REQUIRE_DATA(motion, SO_REF "InverseKinematics/arm26_InverseKinematics.mot");
    TLBF_REQUIRE_DATA(setup, SO_REF "InverseDynamics/arm26_Setup_InverseDynamics.xml");
    const char *dir = tlbf_test_tmpdir();
    char args[8192], a[4096], b[4096];
    snprintf(a, sizeof a, "%s/id_setup.sto", dir);
    snprintf(b, sizeof b, "%s/id_hand.sto", dir);
    snprintf(args, sizeof args, "invdyn '%s' '%s' --setup '%s' --out '%s'", model, motion, setup,
             a);
    assert_int_equal(tlbf_test_run_tlbf(args, NULL, NULL), 0);
    snprintf(args, sizeof args, "invdyn '%s' '%s' --lowpass 6 --out '%s'", model, motion, b);
    assert_int_equal(tlbf_test_run_tlbf(args, NULL, NULL), 0);
    tlbf_test_assert_same_file(a, b);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_analyze_tool_fields),
        cmocka_unit_test(test_forward_and_inverse_dynamics_tools),
        cmocka_unit_test(test_refusals_name_file_line_element),
    };
    const struct CMUnitTest reference[] = {
        cmocka_unit_test(test_arm26_tutorial_setups),
        cmocka_unit_test(test_cli_so_setup_equals_command_line),
        cmocka_unit_test(test_cli_setup_refusals),
        cmocka_unit_test(test_cli_forward_setup),
        cmocka_unit_test(test_cli_invdyn_setup),
    };
    return tlbf_test_main(argc, argv, tests, reference, NULL, NULL);
}
