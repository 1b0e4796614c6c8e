/* cmd_convert.c - `tlbf convert IN.osim OUT.json`: an OpenSim model into the
 * native format (docs/opensim-import.md, docs/model-format.md). */
#include "cli.h"
#include "tlbf_model.h"

#include <stdio.h>
#include <string.h>

static void help(void)
{
    printf("usage: tlbf convert IN.osim OUT.json [--strict] [--quiet]\n"
           "\n"
           "Read an OpenSim model (document version 10902 to 40000) and write it in\n"
           "tlbf's native JSON format. Elements the reader does not import (markers,\n"
           "non-muscle forces, muscle curves, ...) are listed as notes with their line;\n"
           "elements that would change the dynamics if dropped are errors.\n"
           "\n"
           "options:\n"
           "  --strict   treat every note as an error (exit 1, nothing written)\n"
           "  --quiet    do not print the notes and the summary\n"
           "  --help     this text\n"
           "\n"
           "Before writing, the model gets the checks the native reader makes (positive\n"
           "masses, physical inertias, defaults inside their ranges, ...): a model that\n"
           "fails them is an error and nothing is written. It is written even when it\n"
           "cannot be simulated as it is (for example massless bodies, as in Holzbaur\n"
           "2005's upper_limb.osim); such a problem is printed as a note. OUT.json must\n"
           "not be IN.osim. Exit status: 0 written, 1 error, 2 usage.\n");
}

int tlbf_cmd_convert(int argc, char **argv)
{
    tlbf_cli_option opts[] = {{"--strict", 0, NULL}, {"--quiet", 0, NULL}};
    const char *pos[2];
    int npos = 0, rc;
    if (tlbf_cli_begin(argc, argv, opts, 2, pos, 2, 2, &npos, help,
                       "convert needs IN.osim and OUT.json (tlbf convert --help)", &rc))
        return rc;
    const int quiet = opts[1].value != NULL;
    if (tlbf_same_file(pos[0], pos[1]))
        return tlbf_cli_error("%s: is the input model %s; refusing to overwrite it", pos[1],
                              pos[0]);
    tlbf_osim_options o = {0};
    o.strict = opts[0].value != NULL;
    tlbf_model_desc d;
    tlbf_notes notes = {0, NULL};
    tlbf_error err;
    tlbf_error_clear(&err);
    rc = tlbf_model_read_osim(pos[0], &o, &d, &notes, &err);
    if (!quiet || rc)
        for (int i = 0; i < notes.count; ++i)
            tlbf_cli_note("%s", notes.lines[i]);
    if (rc) {
        tlbf_notes_free(&notes);
        return tlbf_cli_report(&err);
    }
    /* what is written must read back: the native reader's checks first */
    rc = tlbf_model_desc_validate_ex(&d, TLBF_VALIDATE_KINEMATIC, &err);
    if (rc) {
        tlbf_model_desc_free(&d);
        tlbf_notes_free(&notes);
        return tlbf_cli_report(&err);
    }
    tlbf_error verr;
    tlbf_error_clear(&verr);
    int invalid = tlbf_model_desc_validate(&d, &verr) != TLBF_OK;
    if (invalid && !quiet)
        tlbf_cli_note("the model does not pass validation as it is (written anyway): %s",
                      verr.message);
    rc = tlbf_model_write_json(&d, pos[1], &err);
    if (rc) {
        tlbf_model_desc_free(&d);
        tlbf_notes_free(&notes);
        return tlbf_cli_report(&err);
    }
    if (!quiet)
        printf("wrote %s: %d bodies (with ground), %d joints, %d coordinates, %d couplings, "
               "%d muscles, %d wrap objects, %d meshes; %d note%s\n",
               pos[1], d.n_bodies, d.n_joints, d.n_coords, d.n_couplings, d.n_muscles,
               d.n_wrap_objects, d.n_meshes, notes.count, notes.count == 1 ? "" : "s");
    tlbf_model_desc_free(&d);
    tlbf_notes_free(&notes);
    return TLBF_EXIT_OK;
}
