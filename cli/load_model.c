/* load_model.c - reading a model (.osim or native .json, with variant
 * selection) and compiling it, with the library's notes printed the way
 * every subcommand prints them. The reading itself is the library's
 * tlbf_model_read; what is here is the CLI's part: notes on stderr and an
 * error message that always names the file. */
#include "load_model.h"

#include <string.h>

#include "cli.h"

int tlbf_cli_read_model(const char *path, const char *variant, int strict, int quiet,
                        tlbf_model_desc *d, tlbf_error *err)
{
    tlbf_notes notes = {0};
    tlbf_osim_options opt = {strict};
    memset(d, 0, sizeof *d);
    tlbf_error_clear(err);
    int rc = tlbf_model_read(path, variant, &opt, d, &notes, err);
    if (!quiet)
        for (int i = 0; i < notes.count; ++i)
            tlbf_cli_note("%s", notes.lines[i]);
    tlbf_notes_free(&notes);
    if (rc) {
        /* make sure the message names the file */
        if (!strstr(err->message, path)) tlbf_error_prefix(err, "%s: ", path);
        tlbf_model_desc_free(d);
    }
    return rc;
}

int tlbf_cli_load_model(const char *path, const char *variant, int strict, int quiet,
                        tlbf_model_desc *d)
{
    tlbf_error err = {0};
    if (tlbf_cli_read_model(path, variant, strict, quiet, d, &err)) {
        tlbf_cli_report(&err);
        return TLBF_EXIT_FAIL;
    }
    return 0;
}

int tlbf_cli_build_system(const tlbf_model_desc *d, int quiet, tlbf_system **sys, tlbf_error *err)
{
    int rc = tlbf_system_build(d, sys, err);
    if (rc) return rc;
    const tlbf_notes *n = tlbf_system_notes(*sys);
    if (!quiet)
        for (int i = 0; i < n->count; ++i)
            tlbf_cli_note("%s", n->lines[i]);
    return 0;
}
