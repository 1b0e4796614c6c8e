/* cmd_invdyn.c - `tlbf invdyn MODEL MOTION --out FILE.sto`: inverse dynamics
 * over a motion, as OpenSim's InverseDynamicsTool does it (tlbf_dynamics.h). */
#include "cli.h"
#include "tlbf_dynamics.h"
#include "tlbf_model.h"
#include "tlbf_io.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static void help(void)
{
    printf("usage: tlbf invdyn MODEL MOTION.mot [--lowpass HZ] [--variant V] --out FILE.sto\n"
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
           "                 OpenSim's lowpass_cutoff_frequency_for_coordinates\n"
           "  --out FILE     output storage file (required)\n"
           "\n"
           "Every unlocked model coordinate must be in the motion; other columns are\n"
           "ignored (with a note). Differences from OpenSim: docs/validation.md.\n");
}

int tlbf_cmd_invdyn(int argc, char **argv)
{
    tlbf_cli_option opts[] = {
        {"--lowpass", 1, NULL},
        {"--variant", 1, NULL},
        {"--out", 1, NULL},
    };
    const char *pos[2];
    int npos = 0, prc;
    if (tlbf_cli_begin(argc, argv, opts, 3, pos, 2, 2, &npos, help,
                       "invdyn: expected MODEL and MOTION (see 'tlbf invdyn --help')", &prc))
        return prc;
    if (!opts[2].value) {
        tlbf_cli_error("invdyn: --out FILE.sto is required");
        return TLBF_EXIT_USAGE;
    }
    tlbf_invdyn_options o = {.lowpass_hz = -1.0, .source = NULL};
    if (opts[0].value) {
        if (tlbf_cli_double("--lowpass", opts[0].value, &o.lowpass_hz)) return TLBF_EXIT_USAGE;
        if (!(o.lowpass_hz > 0) || !isfinite(o.lowpass_hz)) {
            tlbf_cli_error("invdyn: --lowpass must be a positive frequency in Hz, not '%s'",
                           opts[0].value);
            return TLBF_EXIT_USAGE;
        }
    }

    tlbf_error err;
    tlbf_error_clear(&err);
    tlbf_model_desc d;
    memset(&d, 0, sizeof d);
    tlbf_notes notes = {0, NULL};
    tlbf_osim_options oo = {0};
    tlbf_system *sys = NULL;
    tlbf_table motion, out;
    memset(&motion, 0, sizeof motion);
    memset(&out, 0, sizeof out);
    int code = TLBF_EXIT_OK;

    if (tlbf_model_read(pos[0], opts[1].value, &oo, &d, &notes, &err)) {
        code = tlbf_cli_report(&err);
        goto done;
    }
    for (int i = 0; i < notes.count; ++i) tlbf_cli_note("%s", notes.lines[i]);
    tlbf_notes_free(&notes);
    o.source = pos[1];
    if (tlbf_system_build(&d, &sys, &err) || tlbf_table_read(pos[1], &motion, &err) ||
        tlbf_invdyn_run(sys, &motion, &o, &out, &notes, &err)) {
        code = tlbf_cli_report(&err);
        goto done;
    }
    for (int i = 0; i < notes.count; ++i) tlbf_cli_note("%s", notes.lines[i]);
    if (tlbf_table_write(opts[2].value, &out, &err)) {
        code = tlbf_cli_report(&err);
        goto done;
    }
    printf("invdyn: %d coordinates x %d times%s -> %s\n", out.n_cols, out.n_rows,
           o.lowpass_hz > 0 ? " (low-passed)" : "", opts[2].value);

done:
    tlbf_notes_free(&notes);
    tlbf_table_free(&out);
    tlbf_table_free(&motion);
    if (sys) tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
    return code;
}
