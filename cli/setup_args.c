/* setup_args.c - an OpenSim setup file filling a command's unset arguments
 * (setup_args.h). */
#include "setup_args.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static const char *tool_names[] = {
    [TLBF_SETUP_ANALYZE] = "AnalyzeTool",
    [TLBF_SETUP_FORWARD] = "ForwardTool",
    [TLBF_SETUP_INVERSE_DYNAMICS] = "InverseDynamicsTool",
};

int tlbf_cli_setup_read(const char *path, tlbf_setup_tool want, const char *cmd, tlbf_cli_setup *cs)
{
    memset(cs, 0, sizeof *cs);
    cs->path = path;
    cs->cmd = cmd;
    tlbf_error err;
    if (tlbf_setup_read(path, &cs->s, &err)) return tlbf_cli_report(&err);
    if (cs->s.tool != want)
        return tlbf_cli_error("%s: %s is a <%s> setup; 'tlbf %s' runs <%s> setups", cmd, path,
                              cs->s.tool_element, cmd, tool_names[want]),
               TLBF_EXIT_USAGE;
    if (want == TLBF_SETUP_ANALYZE && !cs->s.has_static_optimization)
        return tlbf_cli_error("%s: %s has no <StaticOptimization> analysis that is on", cmd, path),
               TLBF_EXIT_USAGE;
    return 0;
}

static void note_taken(tlbf_cli_setup *cs, const char *name, const char *value)
{
    size_t n = strlen(cs->taken);
    snprintf(cs->taken + n, sizeof cs->taken - n, "%s%s%s%s", n ? ", " : "", name, value ? " " : "",
             value ? value : "");
}

int tlbf_cli_setup_file(tlbf_cli_setup *cs, const char **slot, const tlbf_setup_file *f,
                        const char *what)
{
    if (*slot) return 0;
    if (!f->path[0])
        return tlbf_cli_error("%s: the setup %s names no <%s>: give %s on the command line",
                              cs->cmd, cs->path, f->element, what),
               TLBF_EXIT_USAGE;
    struct stat sb;
    if (stat(f->path, &sb) != 0)
        return tlbf_cli_error("%s:%d: <%s> names %s, which does not exist (OpenSim resolves it "
                              "against the setup's folder): give %s on the command line",
                              cs->path, f->line, f->element, f->path, what),
               TLBF_EXIT_FAIL;
    *slot = f->path;
    note_taken(cs, what, f->path);
    return 0;
}

void tlbf_cli_setup_number(tlbf_cli_setup *cs, tlbf_cli_option *opt, double v)
{
    if (opt->value || !isfinite(v) ||
        cs->n_numbers == (int)(sizeof cs->numbers / sizeof cs->numbers[0]))
        return;
    char *text = cs->numbers[cs->n_numbers++];
    /* the shortest text that reads back as v: 1e-05, not 1.0000000000000001e-05 */
    for (int digits = 6; digits <= 17; ++digits) {
        snprintf(text, sizeof cs->numbers[0], "%.*g", digits, v);
        if (strtod(text, NULL) == v) break;
    }
    opt->value = text;
    note_taken(cs, opt->name, text);
}

void tlbf_cli_setup_value(tlbf_cli_setup *cs, tlbf_cli_option *opt, const char *value,
                          const char *why)
{
    if (opt->value) return;
    opt->value = value;
    char text[160];
    snprintf(text, sizeof text, "%s (%s)", value, why);
    note_taken(cs, opt->name, text);
}

int tlbf_cli_setup_is_opensim2(const tlbf_cli_setup *cs)
{
    return cs->s.version > 0 && cs->s.version < 30000;
}

void tlbf_cli_setup_flag(tlbf_cli_setup *cs, tlbf_cli_option *opt, int set)
{
    if (opt->value || set != 1) return;
    opt->value = "1";
    note_taken(cs, opt->name, NULL);
}

void tlbf_cli_setup_note(const tlbf_cli_setup *cs)
{
    tlbf_cli_note("%s: from the setup %s: %s", cs->cmd, cs->path,
                  cs->taken[0] ? cs->taken : "nothing (the command line gives everything)");
}
