/* cmd_forward.c - `tlbf forward MODEL --controls FILE --initial-states FILE
 * --out DIR`: forward simulation with muscles, as OpenSim's Forward tool
 * runs it (tlbf_analysis.h, docs/forward.md). */
#include "cli.h"
#include "load_model.h"
#include "setup_args.h"
#include "tlbf_analysis.h"
#include "tlbf_io.h"

#include <stdio.h>
#include <string.h>

static void help(void)
{
    printf("usage: tlbf forward MODEL --controls FILE --initial-states FILE --out DIR\n"
           "                    [--from T] [--to T] [--accuracy A]\n"
           "                    [--muscle-dynamics model|opensim2] [--no-equilibrate]\n"
           "                    [--max-steps N] [--max-rows N] [--max-wall-seconds S]\n"
           "       tlbf forward --setup SETUP.xml [MODEL] --out DIR [options]\n"
           "\n"
           "Forward simulation driven by muscle excitations, as OpenSim's Forward tool runs\n"
           "it: every muscle's activation and fibre length are integrated with the joint\n"
           "coordinates and speeds by one Simbody integrator (one error control), the\n"
           "excitations come from OpenSim controls, and the tendon forces act through the\n"
           "muscle paths.\n"
           "\n"
           "  MODEL                  .osim or native .json model with muscles\n"
           "  --controls FILE        excitations: an OpenSim controls .xml (ControlLinear nodes,\n"
           "                         piecewise linear) or a .sto/.mot with one column per muscle\n"
           "  --initial-states FILE  OpenSim states file (.sto); the row at or before --from is\n"
           "                         the initial state. Its columns must be this model's states\n"
           "  --out DIR              results: DIR/<model>_states.sto (OpenSim's column names),\n"
           "                         <model>_forces.sto (tendon forces, N), <model>_controls.sto\n"
           "  --from T, --to T       time span (default: the first initial state to the last\n"
           "                         control node)\n"
           "  --accuracy A           integrator accuracy (default 1e-5, OpenSim's setup)\n"
           "  --muscle-dynamics D    activation and fibre dynamics: 'model', the muscle\n"
           "                         model's own (OpenSim 4's Thelen2003Muscle);\n"
           "                         'opensim2': OpenSim 2's Thelen2003Muscle, which OpenSim's\n"
           "                         published arm26 forward results were computed with;\n"
           "                         default: opensim2 for .osim files of version below 30000\n"
           "                         with Thelen2003Muscles, model otherwise (a note says)\n"
           "  --no-equilibrate       keep the file's fibre lengths (default: solve for\n"
           "                         fibre-tendon equilibrium, OpenSim's\n"
           "                         solve_for_equilibrium_for_auxiliary_states)\n"           "  --setup FILE           an OpenSim ForwardTool setup: its model, controls file,\n"
           "                         states file, time range, integrator tolerance and\n"
           "                         equilibrium flag fill what the command line leaves unset\n"
           "                         (a note says what was taken; an OpenSim 2 setup also\n"
           "                         gives --muscle-dynamics opensim2; --out stays required)\n"
           "\n"
           "Rows are written at the start, at every control node and at the end, as they are\n"
           "computed: a run that stops keeps what it wrote. Long runs report their progress\n"
           "on stderr. Differences from OpenSim: docs/forward.md.\n");
}

static void print_progress(void *user, const tlbf_progress *p)
{
    (void)user;
    char line[256];
    tlbf_progress_format(p, line, sizeof line);
    fprintf(stderr, "tlbf: progress: %s\n", line);
}

enum {
    CONTROLS,
    STATES,
    OUT,
    FROM,
    TO,
    ACCURACY,
    ACTIVATION,
    NOEQ,
    MAXSTEPS,
    MAXROWS,
    MAXWALL,
    SETUP,
    NOPT
};

static int parse_options(const tlbf_cli_option *o, tlbf_forward_options *f)
{
    tlbf_forward_options_default(f);
    if (o[FROM].value && tlbf_cli_double("--from", o[FROM].value, &f->t_start))
        return TLBF_EXIT_USAGE;
    if (o[TO].value && tlbf_cli_double("--to", o[TO].value, &f->t_end)) return TLBF_EXIT_USAGE;
    if (o[ACCURACY].value &&
        (tlbf_cli_double("--accuracy", o[ACCURACY].value, &f->accuracy) ||
         !(f->accuracy > 0 && f->accuracy < 1)))
        return tlbf_cli_error("forward: --accuracy must be in (0, 1)"), TLBF_EXIT_USAGE;
    if (o[ACTIVATION].value) {
        if (strcmp(o[ACTIVATION].value, "opensim2") == 0)
            f->dynamics = TLBF_MUSCLE_DYNAMICS_OPENSIM2;
        else if (strcmp(o[ACTIVATION].value, "model") == 0)
            f->dynamics = TLBF_MUSCLE_DYNAMICS_MODEL;
        else
            return tlbf_cli_error("forward: --muscle-dynamics is 'model' or 'opensim2', not "
                                  "'%s'",
                                  o[ACTIVATION].value),
                   TLBF_EXIT_USAGE;
    }
    f->equilibrate = !o[NOEQ].value;
    tlbf_run_limits *lim = &f->limits;
    lim->progress = print_progress;
    lim->progress_interval = 2.0; /* a run of a few seconds prints none */
    if (o[MAXSTEPS].value &&
        (tlbf_cli_int("--max-steps", o[MAXSTEPS].value, &lim->max_steps) || lim->max_steps < 1))
        return tlbf_cli_error("forward: --max-steps must be a positive integer"), TLBF_EXIT_USAGE;
    if (o[MAXROWS].value &&
        (tlbf_cli_int("--max-rows", o[MAXROWS].value, &lim->max_rows) || lim->max_rows < 1))
        return tlbf_cli_error("forward: --max-rows must be a positive integer"), TLBF_EXIT_USAGE;
    if (o[MAXWALL].value &&
        (tlbf_cli_double("--max-wall-seconds", o[MAXWALL].value, &lim->max_wall_seconds) ||
         !(lim->max_wall_seconds > 0)))
        return tlbf_cli_error("forward: --max-wall-seconds must be a positive number"),
               TLBF_EXIT_USAGE;
    return 0;
}

/* --setup: the ForwardTool's files and settings where the command line gives none
 * (cli/setup_args.h); the option values point into *cs. */
static int apply_setup(tlbf_cli_option *o, const char **pos, tlbf_cli_setup *cs)
{
    int rc = tlbf_cli_setup_read(o[SETUP].value, TLBF_SETUP_FORWARD, "forward", cs);
    const tlbf_setup *s = &cs->s;
    if (!rc) rc = tlbf_cli_setup_file(cs, &pos[0], &s->model, "MODEL");
    if (!rc) rc = tlbf_cli_setup_file(cs, &o[CONTROLS].value, &s->controls, "--controls");
    if (!rc) rc = tlbf_cli_setup_file(cs, &o[STATES].value, &s->states, "--initial-states");
    if (rc) return rc;
    tlbf_cli_setup_number(cs, &o[FROM], s->initial_time);
    tlbf_cli_setup_number(cs, &o[TO], s->final_time);
    tlbf_cli_setup_number(cs, &o[ACCURACY], s->integrator_tolerance);
    tlbf_cli_setup_flag(cs, &o[NOEQ], s->solve_for_equilibrium == 0);
    if (tlbf_cli_setup_is_opensim2(cs))
        tlbf_cli_setup_value(cs, &o[ACTIVATION], "opensim2",
                             "the setup is an OpenSim 2 document: OpenSim 2 ran it");
    tlbf_cli_setup_note(cs);
    return 0;
}

int tlbf_cmd_forward(int argc, char **argv)
{
    tlbf_cli_option o[NOPT] = {
        {"--controls", 1, NULL},
        {"--initial-states", 1, NULL},
        {"--out", 1, NULL},
        {"--from", 1, NULL},
        {"--to", 1, NULL},
        {"--accuracy", 1, NULL},
        {"--muscle-dynamics", 1, NULL},
        {"--no-equilibrate", 0, NULL},
        {"--max-steps", 1, NULL},
        {"--max-rows", 1, NULL},
        {"--max-wall-seconds", 1, NULL},
        {"--setup", 1, NULL},
    };
    const char *pos[1];
    int npos = 0, prc;
    if (tlbf_cli_begin(argc, argv, o, NOPT, pos, 0, 1, &npos, help, NULL, &prc)) return prc;
    pos[0] = npos ? pos[0] : NULL;
    tlbf_cli_setup setup;
    if (o[SETUP].value) {
        if ((prc = apply_setup(o, pos, &setup))) return prc;
    } else if (npos != 1) {
        tlbf_cli_error("forward: expected MODEL, or --setup FILE (see 'tlbf forward --help')");
        return TLBF_EXIT_USAGE;
    }
    const char *need[3] = {"--controls FILE", "--initial-states FILE", "--out DIR"};
    for (int k = CONTROLS; k <= OUT; ++k)
        if (!o[k].value) return tlbf_cli_error("forward: %s is required", need[k]), TLBF_EXIT_USAGE;
    tlbf_forward_options fo;
    if (parse_options(o, &fo)) return TLBF_EXIT_USAGE;
    fo.states_source = o[STATES].value;

    tlbf_error err;
    tlbf_error_clear(&err);
    tlbf_model_desc d;
    tlbf_notes notes = {0, NULL};
    tlbf_system *sys = NULL;
    tlbf_controls controls;
    tlbf_table initial;
    memset(&controls, 0, sizeof controls);
    memset(&initial, 0, sizeof initial);
    tlbf_forward_result res;
    memset(&res, 0, sizeof res);
    if (tlbf_cli_load_model(pos[0], NULL, 0, 0, &d)) return TLBF_EXIT_FAIL;
    int code = TLBF_EXIT_OK;
    if (tlbf_cli_build_system(&d, 1, &sys, &err) ||
        tlbf_controls_read(o[CONTROLS].value, &controls, &err) ||
        tlbf_table_read(o[STATES].value, &initial, &err)) {
        code = tlbf_cli_report(&err);
        goto done;
    }
    if (initial.unit_note) tlbf_cli_note("%s", initial.unit_note);
    int rc = tlbf_forward_run(sys, &controls, &initial, &fo, o[OUT].value, &res, &notes, &err);
    for (int i = 0; i < notes.count; ++i)
        tlbf_cli_note("%s", notes.lines[i]);
    if (rc) {
        code = tlbf_cli_report(&err);
        if (res.rows > 0)
            tlbf_cli_note("the %ld rows up to t = %g s are kept in %s, %s and %s", res.rows,
                          res.t_reached, res.states_path, res.forces_path, res.controls_path);
        goto done;
    }
    printf("forward: %s from t = %g to %g s: %ld rows, %ld integrator steps -> %s, %s, %s\n",
           d.name, res.t_start, res.t_reached, res.rows, res.steps, res.states_path,
           res.forces_path, res.controls_path);

done:
    tlbf_notes_free(&notes);
    tlbf_controls_free(&controls);
    tlbf_table_free(&initial);
    if (sys) tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
    return code;
}
