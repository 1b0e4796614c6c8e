/* cmd_info.c - `tlbf info MODEL [--json]`: bodies, coordinates with ranges
 * and locks, constraints, independent degrees of freedom n - m_C, muscles. */
#include <stdio.h>

#include "cli.h"
#include "load_model.h"
#include "model_report.h"

static void help(void)
{
    printf("usage: tlbf info MODEL [--json] [--variant NAME] [--strict]\n\n"
           "Summarize a model (.osim or native .json): bodies, joints, coordinates with\n"
           "ranges, defaults and locks, coupling constraints, the independent degrees of\n"
           "freedom n - m_C of the compiled system, muscles.\n\n"
           "  --json          print the summary as JSON (keys: name, coordinates, constraints,\n"
           "                  dof, muscles, n, bodies, joints, couplings, system, ...)\n"
           "  --variant NAME  variant of a native file that holds several\n"
           "  --strict        .osim: unsupported elements are errors, not notes\n\n"
           "When the model cannot be compiled for dynamics (e.g. massless moving bodies),\n"
           "the counts come from the description and the reason is reported.\n");
}

int tlbf_cmd_info(int argc, char **argv)
{
    tlbf_cli_option o[] = {{"--json", 0, NULL}, {"--variant", 1, NULL}, {"--strict", 0, NULL}};
    const char *pos[1];
    int npos = 0, rc;
    if (tlbf_cli_begin(argc, argv, o, 3, pos, 1, 1, &npos, help,
                       "info: expected one MODEL argument (see 'tlbf info --help')", &rc))
        return rc;
    int json = o[0].value != NULL;
    const char *variant = o[1].value;
    tlbf_model_desc d;
    if (tlbf_cli_load_model(pos[0], variant, o[2].value != NULL, 0, &d)) return TLBF_EXIT_FAIL;
    tlbf_system *sys = NULL;
    tlbf_error err = {0};
    int brc = tlbf_cli_build_system(&d, 0, &sys, &err);
    if (brc) tlbf_cli_note("%s: dynamics not available: %s", pos[0], err.message);
    if (json) {
        tlbf_cli_put_json(tlbf_cli_info_json(&d, variant, sys, brc ? err.message : NULL), 17);
    } else {
        tlbf_cli_info_text(stdout, &d, variant, sys, brc ? err.message : NULL, 0);
    }
    tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
    return TLBF_EXIT_OK;
}
