/* osim_setup.c - OpenSim tool setup files (tlbf_setup_read; docs/opensim-import.md,
 * "Setup files"): the elements tlbf's so, forward and invdyn commands take from an
 * AnalyzeTool, ForwardTool or InverseDynamicsTool, over the .osim reader's XML layer
 * (errors with file:line, strict numbers). */
#define _POSIX_C_SOURCE 200809L /* strtok_r */
#include "osim_internal.h"

#include <ctype.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The tools tlbf runs, and the others OpenSim has (named in the refusal). */
static const struct {
    const char *element;
    tlbf_setup_tool tool;
} tools[] = {
    {"AnalyzeTool", TLBF_SETUP_ANALYZE},
    {"ForwardTool", TLBF_SETUP_FORWARD},
    {"InverseDynamicsTool", TLBF_SETUP_INVERSE_DYNAMICS},
};
static const char *const other_tools[] = {"CMCTool", "RRATool", "ScaleTool",
                                          "InverseKinematicsTool", "MocoStudy"};

/* The first element called name below e (depth first), e.g. the controls_file of a
 * ControlSetController inside the ForwardTool's ControllerSet. */
static xmlNodePtr find_below(xmlNodePtr e, const char *name)
{
    for (xmlNodePtr k = osim_first_elem(e); k; k = osim_next_elem(k)) {
        if (osim_tag_is(k, name)) return k;
        xmlNodePtr deeper = find_below(k, name);
        if (deeper) return deeper;
    }
    return NULL;
}

/* name resolved against the setup file's folder, as OpenSim's tools resolve it */
static int resolve(osim_ctx *c, xmlNodePtr at, const char *setup, const char *name, char *out,
                   size_t size)
{
    const char *slash = strrchr(setup, '/');
    int n;
    if (name[0] == '/' || !slash)
        n = snprintf(out, size, "%s", name);
    else
        n = snprintf(out, size, "%.*s/%s", (int)(slash - setup), setup, name);
    if (n < 0 || (size_t)n >= size)
        return osim_fail(c, at, TLBF_EPARSE, "<%s>: the path '%.80s...' is too long", osim_tag(at),
                         name);
    return 0;
}

/* The trimmed text of element p; NULL (and *rc) on no memory. */
static char *trimmed_text(osim_ctx *c, xmlNodePtr p, int *rc)
{
    char *s = osim_text_of(p);
    if (!s) {
        *rc = osim_oom(c);
        return NULL;
    }
    size_t a = 0, b = strlen(s);
    while (a < b && isspace((unsigned char)s[a]))
        ++a;
    while (b > a && isspace((unsigned char)s[b - 1]))
        --b;
    memmove(s, s + a, b - a);
    s[b - a] = '\0';
    return s;
}

/* File element p (may be NULL) into f: resolved path, element and line. */
static int read_file_element(osim_ctx *c, xmlNodePtr p, const char *name, const char *setup,
                             tlbf_setup_file *f)
{
    memset(f, 0, sizeof *f);
    snprintf(f->element, sizeof f->element, "%s", name);
    if (!p) return 0;
    int rc = 0;
    char *s = trimmed_text(c, p, &rc);
    if (!s) return rc;
    f->line = (int)xmlGetLineNo(p);
    if (s[0]) rc = resolve(c, p, setup, s, f->path, sizeof f->path);
    free(s);
    return rc;
}

/* One optional number of element e; NAN when absent. */
static int read_number(osim_ctx *c, xmlNodePtr e, const char *name, double *v)
{
    int found = 0;
    *v = NAN;
    return osim_get_numbers(c, e, name, v, 1, &found);
}

/* One optional true/false of element e; -1 when absent. */
static int read_flag(osim_ctx *c, xmlNodePtr e, const char *name, int *v)
{
    int found = 0;
    *v = -1;
    int rc = osim_get_bool(c, e, name, v, &found);
    if (!found) *v = -1;
    return rc;
}

/* <force_set_files>: file names separated by white space. */
static int read_force_sets(osim_ctx *c, xmlNodePtr tool, const char *setup, tlbf_setup *s)
{
    xmlNodePtr p = osim_child(tool, "force_set_files");
    if (!p) return 0;
    int rc = 0;
    char *text = trimmed_text(c, p, &rc);
    if (!text) return rc;
    char *save = NULL;
    for (char *tok = strtok_r(text, " \t\r\n", &save); tok && !rc;
         tok = strtok_r(NULL, " \t\r\n", &save)) {
        if (s->n_force_sets == TLBF_SETUP_MAX_FORCE_SETS) {
            rc = osim_fail(c, p, TLBF_EUNSUPPORTED,
                           "<force_set_files>: more than %d files (tlbf reads up to %d)",
                           TLBF_SETUP_MAX_FORCE_SETS, TLBF_SETUP_MAX_FORCE_SETS);
            break;
        }
        tlbf_setup_file *f = &s->force_sets[s->n_force_sets++];
        snprintf(f->element, sizeof f->element, "force_set_files");
        f->line = (int)xmlGetLineNo(p);
        rc = resolve(c, p, setup, tok, f->path, sizeof f->path);
    }
    free(text);
    return rc;
}

/* The first StaticOptimization analysis of the tool that is on. */
static int read_static_optimization(osim_ctx *c, xmlNodePtr tool, tlbf_setup *s)
{
    xmlNodePtr set = osim_child(tool, "AnalysisSet");
    xmlNodePtr objects = set ? osim_objects_of(set) : NULL;
    for (xmlNodePtr a = osim_first_elem(objects); a; a = osim_next_elem(a)) {
        if (!osim_tag_is(a, "StaticOptimization")) continue;
        int on = 1, found = 0, rc = osim_get_bool(c, a, "on", &on, &found);
        if (rc) return rc;
        if (!on) continue;
        s->has_static_optimization = 1;
        if ((rc = read_number(c, a, "activation_exponent", &s->activation_exponent)) ||
            (rc = read_flag(c, a, "use_muscle_physiology", &s->use_muscle_physiology)) ||
            (rc = read_flag(c, a, "use_model_force_set", &s->use_model_force_set)) ||
            (rc = read_number(c, a, "start_time", &s->so_start_time)) ||
            (rc = read_number(c, a, "end_time", &s->so_end_time)))
            return rc;
        return 0;
    }
    return 0;
}

/* The tool element of the document: which one, or why tlbf does not run it. */
static int find_tool(osim_ctx *c, xmlNodePtr *tool, tlbf_setup *s)
{
    xmlNodePtr root = xmlDocGetRootElement(c->doc);
    xmlNodePtr holder = root;
    if (root && osim_tag_is(root, "OpenSimDocument")) {
        int rc = osim_read_version(c, root);
        if (rc) return rc;
        s->version = c->version;
    } else {
        holder = NULL; /* a bare tool element */
    }
    for (xmlNodePtr k = holder ? osim_first_elem(holder) : root; k;
         k = holder ? osim_next_elem(k) : NULL) {
        for (size_t i = 0; i < sizeof tools / sizeof tools[0]; ++i)
            if (osim_tag_is(k, tools[i].element)) {
                *tool = k;
                s->tool = tools[i].tool;
                snprintf(s->tool_element, sizeof s->tool_element, "%s", tools[i].element);
                return 0;
            }
        for (size_t i = 0; i < sizeof other_tools / sizeof other_tools[0]; ++i)
            if (osim_tag_is(k, other_tools[i]))
                return osim_fail(c, k, TLBF_EUNSUPPORTED,
                                 "<%s>: tlbf runs the setups of AnalyzeTool (static "
                                 "optimization), ForwardTool and InverseDynamicsTool, not this "
                                 "tool",
                                 other_tools[i]);
    }
    return osim_fail(c, root, TLBF_EPARSE,
                     "no <AnalyzeTool>, <ForwardTool> or <InverseDynamicsTool>: not an OpenSim "
                     "setup file tlbf reads");
}

/* Every field tlbf takes, absent ones marked. */
static int read_tool(osim_ctx *c, xmlNodePtr tool, const char *setup, tlbf_setup *s)
{
    static const struct {
        const char *element;
        size_t offset;
        int anywhere; /* below the tool (controls_file of a ControlSetController) */
    } files[] = {
        {"model_file", offsetof(tlbf_setup, model), 0},
        {"coordinates_file", offsetof(tlbf_setup, coordinates), 0},
        {"states_file", offsetof(tlbf_setup, states), 0},
        {"controls_file", offsetof(tlbf_setup, controls), 1},
        {"external_loads_file", offsetof(tlbf_setup, external_loads), 0},
        {"results_directory", offsetof(tlbf_setup, results_directory), 0},
    };
    int rc = 0;
    for (size_t i = 0; !rc && i < sizeof files / sizeof files[0]; ++i) {
        xmlNodePtr p = files[i].anywhere ? find_below(tool, files[i].element)
                                         : osim_child(tool, files[i].element);
        rc = read_file_element(c, p, files[i].element, setup,
                               (tlbf_setup_file *)((char *)s + files[i].offset));
    }
    if (rc || (rc = read_force_sets(c, tool, setup, s)) ||
        (rc = read_flag(c, tool, "replace_force_set", &s->replace_force_set)) ||
        (rc = read_number(c, tool, "initial_time", &s->initial_time)) ||
        (rc = read_number(c, tool, "final_time", &s->final_time)) ||
        (rc = read_number(c, tool, "lowpass_cutoff_frequency_for_coordinates", &s->lowpass_hz)) ||
        (rc = read_number(c, tool, "integrator_error_tolerance", &s->integrator_tolerance)) ||
        (rc = read_flag(c, tool, "solve_for_equilibrium_for_auxiliary_states",
                        &s->solve_for_equilibrium)))
        return rc;
    double range[2];
    int found = 0;
    if ((rc = osim_get_numbers(c, tool, "time_range", range, 2, &found))) return rc;
    if (found) s->initial_time = range[0], s->final_time = range[1];
    return read_static_optimization(c, tool, s);
}

/* path: read the file; else buf[0..len), named source in messages */
static int read_setup(const char *path, const char *buf, size_t len, const char *source,
                      tlbf_setup *s, tlbf_error *err)
{
    tlbf_error_clear(err);
    memset(s, 0, sizeof *s);
    s->replace_force_set = s->solve_for_equilibrium = -1;
    s->use_muscle_physiology = s->use_model_force_set = -1;
    s->initial_time = s->final_time = s->lowpass_hz = s->integrator_tolerance = NAN;
    s->activation_exponent = s->so_start_time = s->so_end_time = NAN;
    osim_ctx c;
    memset(&c, 0, sizeof c);
    c.src = source;
    c.err = err;
    int rc = osim_read_doc(&c, buf, len, path);
    xmlNodePtr tool = NULL;
    if (!rc) rc = find_tool(&c, &tool, s);
    if (!rc) rc = read_tool(&c, tool, source, s);
    if (c.doc) xmlFreeDoc(c.doc);
    return rc;
}

int tlbf_setup_read(const char *path, tlbf_setup *s, tlbf_error *err)
{
    if (!path || !s) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_setup_read: NULL argument");
    return read_setup(path, NULL, 0, path, s, err);
}

int tlbf_setup_read_memory(const char *buf, size_t len, const char *source_name, tlbf_setup *s,
                           tlbf_error *err)
{
    if (!buf || !source_name || !s)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_setup_read_memory: NULL argument");
    return read_setup(NULL, buf, len, source_name, s, err);
}
