/* cmd_so.c - `tlbf so MODEL MOTION --out DIR ...`: static optimization as
 * OpenSim's StaticOptimization computes it (tlbf_analysis.h,
 * docs/static-optimization.md). Rows are written as frames are solved, so a
 * run that stops keeps the frames before the stop. */
#define _POSIX_C_SOURCE 200809L /* mkdir */
#include "cli.h"
#include "load_model.h"
#include "setup_args.h"
#include "so_compare.h"
#include "tlbf_analysis.h"
#include "tlbf_io.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static void help(void)
{
    printf("usage: tlbf so MODEL MOTION --out DIR [--lowpass HZ] [--activation-exponent P]\n"
           "               [--no-physiology] [--reserves FILE] [--solver sphere|active-set|ipopt]\n"
           "               [--from T] [--to T] [--variant V] [--count-passive]\n"
           "               [--physiology opensim2|opensim4]\n"
           "       tlbf so --setup SETUP.xml [MODEL [MOTION]] [options]\n"
           "\n"
           "Static optimization, as OpenSim's StaticOptimization analysis computes it: the\n"
           "motion is processed as by 'tlbf invdyn' (low-pass filter, quintic splines), and at\n"
           "every frame the muscle activations (and reserve controls) minimize the sum of\n"
           "activations to the power P while the muscles' generalized forces equal the inverse\n"
           "dynamics ones (on the constraint manifold for constrained models).\n"
           "\n"
           "  --out DIR                 results: DIR/<model>_StaticOptimization_activation.sto\n"
           "                            and DIR/<model>_StaticOptimization_force.sto (required)\n"
           "  --lowpass HZ              coordinate filter cut-off (default: none)\n"
           "  --activation-exponent P   objective sum a^P (default 2; P != 2 uses Ipopt)\n"
           "  --no-physiology           force = activation x max isometric force (default:\n"
           "                            force-length-velocity of a rigid tendon at the frame)\n"
           "  --count-passive           count passive fibre forces (OpenSim does not)\n"
           "  --physiology R            whose force per unit activation: 'opensim4' (rigid\n"
           "                            tendon, calcInextensibleTendonActiveFiberForce) or\n"
           "                            'opensim2' (isometric force with elastic tendon times\n"
           "                            a generic force-velocity factor, as OpenSim 2.x);\n"
           "                            default: opensim2 for .osim files of version below\n"
           "                            30000 with Thelen2003Muscles, opensim4 otherwise\n"
           "  --reserves FILE           OpenSim ForceSet file of CoordinateActuator reserves\n"
           "  --solver S                QP solver for P = 2 (default sphere)\n"
           "  --from T, --to T          frames with T_from <= t <= T_to (default: all)\n"
           "  --variant V               variant of a native model file\n"
           "  --setup FILE              an OpenSim AnalyzeTool setup with a StaticOptimization\n"
           "                            analysis: its model, coordinates file, force set file\n"
           "                            (reserves), lowpass, exponent, physiology and time\n"
           "                            range fill what the command line leaves unset (a note\n"
           "                            says what was taken); an OpenSim 2 setup also gives\n"
           "                            --physiology opensim2. --out stays required, so that\n"
           "                            OpenSim's results in the setup's results folder are\n"
           "                            never overwritten\n"
           "\n"
           "Frames the muscles cannot meet are solved in the least-squares sense, reported\n"
           "with their residual, written, and make the exit status 1. docs/static-optimization.md\n"
           "compares the results with OpenSim's.\n");
}

enum {
    O_OUT,
    O_LOWPASS,
    O_EXP,
    O_NOPHYS,
    O_RES,
    O_SOLVER,
    O_FROM,
    O_TO,
    O_VARIANT,
    O_PASSIVE,
    O_SETUP,
    O_RULES,
    NOPT
};

static int parse_options(tlbf_cli_option *opts, tlbf_so_options *o)
{
    tlbf_so_options_default(o);
    if (opts[O_LOWPASS].value) {
        if (tlbf_cli_double("--lowpass", opts[O_LOWPASS].value, &o->lowpass_hz))
            return TLBF_EXIT_USAGE;
        if (!(o->lowpass_hz > 0) || !isfinite(o->lowpass_hz))
            return tlbf_cli_error("so: --lowpass must be a positive frequency in Hz, not '%s'",
                                  opts[O_LOWPASS].value),
                   TLBF_EXIT_USAGE;
    }
    if (opts[O_EXP].value) {
        if (tlbf_cli_double("--activation-exponent", opts[O_EXP].value, &o->exponent))
            return TLBF_EXIT_USAGE;
        if (!(o->exponent >= 1.0) || !isfinite(o->exponent))
            return tlbf_cli_error("so: --activation-exponent must be a number of at least 1, "
                                  "not '%s'",
                                  opts[O_EXP].value),
                   TLBF_EXIT_USAGE;
        if (o->exponent != 2.0) o->solver = TLBF_QP_IPOPT;
    }
    if (opts[O_SOLVER].value) {
        tlbf_error e;
        tlbf_error_clear(&e);
        const char *s = opts[O_SOLVER].value;
        if (tlbf_qp_solver_from_name(s, &o->solver, &e) ||
            (o->solver != TLBF_QP_SPHERE && o->solver != TLBF_QP_ACTIVE_SET &&
             o->solver != TLBF_QP_IPOPT))
            return tlbf_cli_error("so: --solver must be sphere, active-set or ipopt, not '%s'", s),
                   TLBF_EXIT_USAGE;
        if (o->exponent != 2.0 && o->solver != TLBF_QP_IPOPT)
            return tlbf_cli_error("so: --activation-exponent %g is not a QP: --solver %s takes "
                                  "exponent 2 only (use ipopt)",
                                  o->exponent, s),
                   TLBF_EXIT_USAGE;
    }
    const int which[2] = {O_FROM, O_TO};
    double *dst[2] = {&o->t_from, &o->t_to};
    for (int i = 0; i < 2; ++i)
        if (opts[which[i]].value &&
            tlbf_cli_double(opts[which[i]].name, opts[which[i]].value, dst[i]))
            return TLBF_EXIT_USAGE;
    if (!(o->t_from <= o->t_to))
        return tlbf_cli_error("so: --from %g is after --to %g", o->t_from, o->t_to),
               TLBF_EXIT_USAGE;
    o->physiology = !opts[O_NOPHYS].value;
    o->count_passive = opts[O_PASSIVE].value != NULL;
    const char *rules = opts[O_RULES].value;
    if (rules && strcmp(rules, "opensim2") == 0)
        o->rules = TLBF_OPENSIM_2;
    else if (rules && strcmp(rules, "opensim4") == 0)
        o->rules = TLBF_OPENSIM_4;
    else if (rules)
        return tlbf_cli_error("so: --physiology is 'opensim2' or 'opensim4', not '%s'", rules),
               TLBF_EXIT_USAGE;
    if (rules && !o->physiology)
        return tlbf_cli_error("so: --physiology %s and --no-physiology exclude each other", rules),
               TLBF_EXIT_USAGE;
    return 0;
}

typedef struct writers {
    tlbf_sto_writer act, force;
    const tlbf_system *sys;
    int unmet_printed;
} writers;

/* How many unmet frames get a note of their own (the summary counts all). */
#define SO_UNMET_NOTES 10

static int write_frame(void *user, const tlbf_so_frame *fr, tlbf_error *err)
{
    writers *w = user;
    if (!fr->met && w->unmet_printed++ < SO_UNMET_NOTES)
        tlbf_cli_note("so: time %.8g: the actuators cannot meet the demand: residual %.6g at "
                      "coordinate '%s'%s",
                      fr->time, fr->residual, tlbf_system_coordinate_name(w->sys, fr->worst_row),
                      w->unmet_printed == SO_UNMET_NOTES ? " (further frames: the summary)" : "");
    int rc = tlbf_sto_writer_row(&w->act, fr->time, fr->activation, err);
    return rc ? rc : tlbf_sto_writer_row(&w->force, fr->time, fr->force, err);
}

static int open_writers(const char *dir, const char *model, const tlbf_system *sys,
                        const tlbf_so_options *o, writers *w, tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    int nc = d->n_muscles + (o->reserves ? o->reserves->count : 0);
    const char **labels = calloc((size_t)nc + 1, sizeof *labels);
    if (!labels) return tlbf_error_set(err, TLBF_ENOMEM, "so: out of memory");
    tlbf_so_labels(sys, o, labels);
    char path[4400];
    snprintf(path, sizeof path, "%s/%s_StaticOptimization_activation.sto", dir, model);
    int rc = tlbf_sto_writer_open(&w->act, path, "Static Optimization", nc, labels, 0, err);
    snprintf(path, sizeof path, "%s/%s_StaticOptimization_force.sto", dir, model);
    if (!rc) rc = tlbf_sto_writer_open(&w->force, path, "Static Optimization", nc, labels, 0, err);
    free(labels);
    return rc;
}

static int close_writers(writers *w, int code)
{
    tlbf_error err;
    tlbf_error_clear(&err);
    if (w->act.f && tlbf_sto_writer_close(&w->act, &err)) code = tlbf_cli_report(&err);
    if (w->force.f && tlbf_sto_writer_close(&w->force, &err)) code = tlbf_cli_report(&err);
    return code;
}

static int report_summary(const tlbf_system *sys, const tlbf_so_summary *s,
                          const tlbf_so_options *o, const char *dir, const char *model)
{
    printf("so: %d muscles + %d reserves x %d frames (%s, exponent %g, %s) -> "
           "%s/%s_StaticOptimization_{activation,force}.sto\n",
           s->n_muscles, s->n_reserves, s->n_frames, tlbf_qp_solver_name(o->solver), o->exponent,
           !o->physiology ? "no physiology"
                          : (s->rules == TLBF_OPENSIM_2 ? "physiology opensim2" : "physiology"),
           dir, model);
    if (s->n_not_optimal)
        tlbf_cli_note("so: %d of %d frames: the solver did not certify optimality (see the "
                      "status in docs/static-optimization.md)",
                      s->n_not_optimal, s->n_frames);
    if (!s->n_unmet) return TLBF_EXIT_OK;
    return tlbf_cli_error("so: the actuators cannot meet the inverse-dynamics forces at %d of %d "
                          "frames (worst residual %.6g at coordinate '%s', time %.8g); their "
                          "activations are the least-squares best within the bounds (written); "
                          "add reserve actuators (--reserves) or check the motion",
                          s->n_unmet, s->n_frames, s->worst_residual,
                          tlbf_system_coordinate_name(sys, s->worst_coordinate), s->worst_time);
}

static int run(const char *const *pos, tlbf_cli_option *opts, tlbf_so_options *o)
{
    tlbf_error err;
    tlbf_error_clear(&err);
    tlbf_model_desc d;
    tlbf_system *sys = NULL;
    tlbf_table motion;
    tlbf_so_reserves res = {0, NULL};
    tlbf_notes notes = {0, NULL};
    writers w;
    memset(&w, 0, sizeof w);
    memset(&motion, 0, sizeof motion);
    if (tlbf_cli_load_model(pos[0], opts[O_VARIANT].value, 0, 0, &d)) return TLBF_EXIT_FAIL;
    int code = TLBF_EXIT_OK;
    const char *dir = opts[O_OUT].value;
    const char *model = d.name && d.name[0] ? d.name : "model";
    if (tlbf_cli_build_system(&d, 1, &sys, &err) || tlbf_table_read(pos[1], &motion, &err) ||
        (opts[O_RES].value && tlbf_so_reserves_read(opts[O_RES].value, sys, &res, &err))) {
        code = tlbf_cli_report(&err);
        goto done;
    }
    if (motion.unit_note) tlbf_cli_note("%s", motion.unit_note);
    if (res.count) o->reserves = &res;
    if (tlbf_cli_make_dirs(dir)) {
        code = tlbf_cli_error("so: cannot create the output folder %s: %s", dir, strerror(errno));
        goto done;
    }
    w.sys = sys;
    o->source = pos[1];
    tlbf_so_summary sum;
    if (open_writers(dir, model, sys, o, &w, &err) ||
        tlbf_so_run(sys, &motion, o, write_frame, &w, &sum, &notes, &err)) {
        for (int i = 0; i < notes.count; ++i)
            tlbf_cli_note("%s", notes.lines[i]);
        code = tlbf_cli_report(&err);
        if (w.act.f && w.act.rows)
            tlbf_cli_note("so: the %ld frames solved before the stop are in %s", w.act.rows, dir);
        goto done;
    }
    for (int i = 0; i < notes.count; ++i)
        tlbf_cli_note("%s", notes.lines[i]);
    code = close_writers(&w, TLBF_EXIT_OK);
    if (code == TLBF_EXIT_OK) code = report_summary(sys, &sum, o, dir, model);
done:
    code = close_writers(&w, code);
    tlbf_notes_free(&notes);
    tlbf_so_reserves_free(&res);
    tlbf_table_free(&motion);
    if (sys) tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
    return code;
}

/* --setup: the AnalyzeTool's files and StaticOptimization settings where the
 * command line gives none (cli/setup_args.h). */
static int apply_setup(tlbf_cli_option *opts, const char **pos, tlbf_cli_setup *cs)
{
    int rc = tlbf_cli_setup_read(opts[O_SETUP].value, TLBF_SETUP_ANALYZE, "so", cs);
    const tlbf_setup *s = &cs->s;
    if (!rc && s->n_force_sets > 1)
        return tlbf_cli_error("so: the setup %s names %d force set files; tlbf so reads one "
                              "reserve file (--reserves FILE)",
                              cs->path, s->n_force_sets),
               TLBF_EXIT_USAGE;
    if (!rc) rc = tlbf_cli_setup_file(cs, &pos[0], &s->model, "MODEL");
    if (!rc) rc = tlbf_cli_setup_file(cs, &pos[1], &s->coordinates, "MOTION");
    if (!rc && s->n_force_sets == 1)
        rc = tlbf_cli_setup_file(cs, &opts[O_RES].value, &s->force_sets[0], "--reserves");
    if (rc) return rc;
    if (s->lowpass_hz > 0) tlbf_cli_setup_number(cs, &opts[O_LOWPASS], s->lowpass_hz);
    tlbf_cli_setup_number(cs, &opts[O_EXP], s->activation_exponent);
    tlbf_cli_setup_flag(cs, &opts[O_NOPHYS], s->use_muscle_physiology == 0);
    if (!opts[O_NOPHYS].value && tlbf_cli_setup_is_opensim2(cs))
        tlbf_cli_setup_value(cs, &opts[O_RULES], "opensim2",
                             "the setup is an OpenSim 2 document: OpenSim 2 ran it");
    tlbf_cli_setup_number(cs, &opts[O_FROM], s->initial_time);
    tlbf_cli_setup_number(cs, &opts[O_TO], s->final_time);
    tlbf_cli_setup_note(cs);
    return 0;
}

int tlbf_cmd_so(int argc, char **argv)
{
    tlbf_cli_option opts[NOPT] = {
        [O_OUT] = {"--out", 1, NULL},
        [O_LOWPASS] = {"--lowpass", 1, NULL},
        [O_EXP] = {"--activation-exponent", 1, NULL},
        [O_NOPHYS] = {"--no-physiology", 0, NULL},
        [O_RES] = {"--reserves", 1, NULL},
        [O_SOLVER] = {"--solver", 1, NULL},
        [O_FROM] = {"--from", 1, NULL},
        [O_TO] = {"--to", 1, NULL},
        [O_VARIANT] = {"--variant", 1, NULL},
        [O_PASSIVE] = {"--count-passive", 0, NULL},
        [O_SETUP] = {"--setup", 1, NULL},
        [O_RULES] = {"--physiology", 1, NULL},
    };
    const char *pos[2];
    int npos = 0, prc;
    if (tlbf_cli_begin(argc, argv, opts, NOPT, pos, 0, 2, &npos, help, NULL, &prc)) return prc;
    pos[1] = npos > 1 ? pos[1] : NULL;
    pos[0] = npos > 0 ? pos[0] : NULL;
    tlbf_cli_setup setup;
    /* the setup's initial_time as OpenSim's AnalyzeTool reads it (tlbf_so_options) */
    const int opensim_start = opts[O_SETUP].value && !opts[O_FROM].value;
    if (opts[O_SETUP].value) {
        if ((prc = apply_setup(opts, pos, &setup))) return prc;
    } else if (npos != 2) {
        tlbf_cli_error("so: expected MODEL and MOTION, or --setup FILE (see 'tlbf so --help')");
        return TLBF_EXIT_USAGE;
    }
    if (!opts[O_OUT].value) {
        tlbf_cli_error("so: --out DIR is required");
        return TLBF_EXIT_USAGE;
    }
    tlbf_so_options o;
    int rc = parse_options(opts, &o);
    o.from_sample_at_or_before = opensim_start;
    return rc ? rc : run(pos, opts, &o);
}

/* ------------------------------------------------ the demo's so step */

/* RMS over the rows of column c of a against the same label of b. */
static double rms_column(const tlbf_table *a, const tlbf_table *b, int c)
{
    int cb = tlbf_table_find(b, a->labels[c]);
    if (cb < 0 || a->n_rows != b->n_rows) return INFINITY;
    double s = 0.0;
    for (int k = 0; k < a->n_rows; ++k) {
        double d = a->data[(size_t)k * a->n_cols + c] - b->data[(size_t)k * b->n_cols + cb];
        s += d * d;
    }
    return sqrt(s / (a->n_rows ? a->n_rows : 1));
}

static void worst_column(const tlbf_table *a, const tlbf_table *b, double *worst, char *name,
                         size_t size)
{
    *worst = 0.0;
    for (int c = 0; c < a->n_cols; ++c) {
        double r = rms_column(a, b, c);
        if (r > *worst || c == 0) {
            *worst = r;
            snprintf(name, size, "%s", a->labels[c]);
        }
    }
}

int tlbf_so_compare_arm26(const char *data_dir, int physiology, tlbf_so_comparison *out,
                          tlbf_error *err)
{
    char model_path[4200], motion_path[4200], ref[2][4200];
    const char *base = "arm26/reference_results_opensim-models";
    const char *folder = physiology ? "PhysiologicalResults" : "NonphysiologicalResults";
    snprintf(model_path, sizeof model_path, "%s/arm26/arm26.osim", data_dir);
    snprintf(motion_path, sizeof motion_path,
             "%s/%s/InverseKinematics/arm26_InverseKinematics.mot", data_dir, base);
    for (int i = 0; i < 2; ++i)
        snprintf(ref[i], sizeof ref[i], "%s/%s/StaticOptimization/%s/arm26_StaticOptimization_%s.sto",
                 data_dir, base, folder, i ? "force" : "activation");
    memset(out, 0, sizeof *out);
    tlbf_model_desc d;
    tlbf_system *sys = NULL;
    tlbf_table motion, ra, rf, a, f;
    memset(&motion, 0, sizeof motion);
    memset(&ra, 0, sizeof ra);
    memset(&rf, 0, sizeof rf);
    memset(&a, 0, sizeof a);
    memset(&f, 0, sizeof f);
    int rc = tlbf_model_read(model_path, NULL, NULL, &d, NULL, err);
    if (rc) return rc;
    tlbf_so_options o;
    tlbf_so_options_default(&o);
    o.lowpass_hz = 6.0; /* the tutorial's setup file */
    o.physiology = physiology;
    o.rules = TLBF_OPENSIM_2; /* the reference's setup files are OpenSim 2.3's */
    tlbf_so_summary sum;
    if (!(rc = tlbf_system_build(&d, &sys, err)) &&
        !(rc = tlbf_table_read(motion_path, &motion, err)) &&
        !(rc = tlbf_table_read(ref[0], &ra, err)) && !(rc = tlbf_table_read(ref[1], &rf, err)) &&
        !(rc = tlbf_so_run_tables(sys, &motion, &o, &a, &f, &sum, NULL, err))) {
        out->frames = sum.n_frames;
        worst_column(&a, &ra, &out->activation_rms, out->activation_muscle,
                     sizeof out->activation_muscle);
        worst_column(&f, &rf, &out->force_rms, out->force_muscle, sizeof out->force_muscle);
    }
    tlbf_table *tabs[] = {&motion, &ra, &rf, &a, &f};
    for (size_t i = 0; i < sizeof tabs / sizeof tabs[0]; ++i)
        tlbf_table_free(tabs[i]);
    if (sys) tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
    return rc;
}
