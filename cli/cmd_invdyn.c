/* cmd_invdyn.c - `tlbf invdyn MODEL MOTION --out FILE.sto`: inverse dynamics
 * over a motion, as OpenSim's InverseDynamicsTool does it (tlbf_dynamics.h). */
#define _POSIX_C_SOURCE 200809L /* stat */
#include "cli.h"
#include "load_model.h"
#include "setup_args.h"
#include "tlbf_dynamics.h"
#include "tlbf_io.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static void help(void)
{
    printf("usage: tlbf invdyn MODEL MOTION.mot [--lowpass HZ] [--variant V] --out FILE.sto\n"
           "       tlbf invdyn --setup SETUP.xml [MODEL [MOTION]] --out FILE.sto [options]\n"
           "\n"
           "Inverse dynamics over a motion, as OpenSim's Inverse Dynamics tool computes it:\n"
           "the coordinates of MOTION (.mot or .sto; degrees or radians as its header says)\n"
           "are optionally low-pass filtered (OpenSim's padding, resampling and zero-phase\n"
           "3rd-order Butterworth), fitted with quintic splines and differentiated, and the\n"
           "generalized forces tau = M qddot + b + g (constraints ignored, muscles excluded)\n"
           "are written to FILE.sto with OpenSim's column names (<coordinate>_moment or\n"
           "<coordinate>_force).\n"
           "\n"
           "  MODEL          .osim or native .json model\n"
           "  --variant V    variant of a native model file (default: the file's default)\n"
           "  --lowpass HZ   cut-off frequency of the coordinate filter (default: none),\n"
           "                 OpenSim's lowpass_cutoff_frequency_for_coordinates; it must be\n"
           "                 below 0.9 x the Nyquist frequency of the (resampled) motion\n"
           "  --out FILE     output storage file (required; not the model or the motion)\n"
           "  --setup FILE   an OpenSim InverseDynamicsTool setup: its model, coordinates file\n"
           "                 and lowpass fill what the command line leaves unset (a note says\n"
           "                 what was taken); every row of the motion is computed, whatever\n"
           "                 its time_range" "\n"
           "\n"
           "Every unlocked model coordinate must be in the motion; other columns are\n"
           "ignored (with a note). Numbers must be decimal (no hex, inf or nan);\n"
           "coordinate values beyond 1e6 are refused with their line. Differences\n"
           "from OpenSim: docs/validation.md.\n");
}

static int parse_lowpass(const char *text, double *hz)
{
    *hz = -1.0; /* no filtering */
    if (!text) return 0;
    if (tlbf_cli_double("--lowpass", text, hz)) return TLBF_EXIT_USAGE;
    if (!(*hz > 0) || !isfinite(*hz)) {
        tlbf_cli_error("invdyn: --lowpass must be a positive frequency in Hz, not '%s'", text);
        return TLBF_EXIT_USAGE;
    }
    return 0;
}

/* --setup: the InverseDynamicsTool's model, coordinates and lowpass where the
 * command line gives none (cli/setup_args.h); the values point into *cs. */
static int apply_setup(tlbf_cli_option *opts, const char **pos, tlbf_cli_setup *cs)
{
    int rc = tlbf_cli_setup_read(opts[3].value, TLBF_SETUP_INVERSE_DYNAMICS, "invdyn", cs);
    if (!rc) rc = tlbf_cli_setup_file(cs, &pos[0], &cs->s.model, "MODEL");
    if (!rc) rc = tlbf_cli_setup_file(cs, &pos[1], &cs->s.coordinates, "MOTION");
    if (rc) return rc;
    if (cs->s.lowpass_hz > 0) tlbf_cli_setup_number(cs, &opts[0], cs->s.lowpass_hz);
    tlbf_cli_setup_note(cs);
    return 0;
}

int tlbf_cmd_invdyn(int argc, char **argv)
{
    tlbf_cli_option opts[] = {
        {"--lowpass", 1, NULL},
        {"--variant", 1, NULL},
        {"--out", 1, NULL},
        {"--setup", 1, NULL},
    };
    const char *pos[2];
    int npos = 0, prc;
    if (tlbf_cli_begin(argc, argv, opts, 4, pos, 0, 2, &npos, help, NULL, &prc)) return prc;
    pos[1] = npos > 1 ? pos[1] : NULL;
    pos[0] = npos > 0 ? pos[0] : NULL;
    tlbf_cli_setup setup;
    if (opts[3].value) {
        if ((prc = apply_setup(opts, pos, &setup))) return prc;
    } else if (npos != 2) {
        tlbf_cli_error("invdyn: expected MODEL and MOTION, or --setup FILE (see 'tlbf invdyn "
                       "--help')");
        return TLBF_EXIT_USAGE;
    }
    const char *out_path = opts[2].value;
    if (!out_path) {
        tlbf_cli_error("invdyn: --out FILE.sto is required");
        return TLBF_EXIT_USAGE;
    }
    for (int i = 0; i < 2; ++i)
        if (tlbf_same_file(pos[i], out_path)) {
            tlbf_cli_error("invdyn: --out %s is the %s file %s itself: writing the forces would "
                           "overwrite it; choose another output file",
                           out_path, i == 0 ? "model" : "motion", pos[i]);
            return TLBF_EXIT_USAGE;
        }
    tlbf_invdyn_options o = {.lowpass_hz = -1.0, .source = pos[1]};
    if (parse_lowpass(opts[0].value, &o.lowpass_hz)) return TLBF_EXIT_USAGE;

    tlbf_error err;
    tlbf_error_clear(&err);
    tlbf_model_desc d;
    tlbf_notes notes = {0, NULL};
    tlbf_system *sys = NULL;
    tlbf_table motion, out;
    memset(&motion, 0, sizeof motion);
    memset(&out, 0, sizeof out);
    if (tlbf_cli_load_model(pos[0], opts[1].value, 0, 0, &d)) return TLBF_EXIT_FAIL;
    int code = TLBF_EXIT_OK;
    if (tlbf_cli_build_system(&d, 1, &sys, &err) || tlbf_table_read(pos[1], &motion, &err)) {
        code = tlbf_cli_report(&err);
        goto done;
    }
    if (motion.unit_note) tlbf_cli_note("%s", motion.unit_note);
    if (tlbf_invdyn_run(sys, &motion, &o, &out, &notes, &err)) {
        code = tlbf_cli_report(&err);
        goto done;
    }
    for (int i = 0; i < notes.count; ++i)
        tlbf_cli_note("%s", notes.lines[i]);
    if (tlbf_table_write(out_path, &out, &err)) {
        code = tlbf_cli_report(&err);
        goto done;
    }
    printf("invdyn: %d coordinates x %d times%s -> %s\n", out.n_cols, out.n_rows,
           o.lowpass_hz > 0 ? " (low-passed)" : "", out_path);

done:
    tlbf_notes_free(&notes);
    tlbf_table_free(&out);
    tlbf_table_free(&motion);
    if (sys) tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
    return code;
}
