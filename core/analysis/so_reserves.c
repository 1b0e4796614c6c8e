/* so_reserves.c - OpenSim's reserve-actuator files for static optimization:
 * the CoordinateActuators of a ForceSet (docs/static-optimization.md), read
 * with libxml2. */
#include "tlbf_analysis.h"

#include <libxml/parser.h>
#include <libxml/tree.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

void tlbf_so_reserves_free(tlbf_so_reserves *r)
{
    if (!r) return;
    for (int i = 0; i < r->count; ++i)
        free(r->items[i].name);
    free(r->items);
    r->items = NULL;
    r->count = 0;
}

static int is(const xmlNode *n, const char *name)
{
    return n->type == XML_ELEMENT_NODE && strcmp((const char *)n->name, name) == 0;
}

/* The trimmed text of child `name` of n into buf; 0 when absent. */
static int child_text(const xmlNode *n, const char *name, char *buf, size_t size)
{
    for (const xmlNode *c = n->children; c; c = c->next) {
        if (!is(c, name)) continue;
        xmlChar *t = xmlNodeGetContent(c);
        const char *s = t ? (const char *)t : "";
        while (*s == ' ' || *s == '\t' || *s == '\n' || *s == '\r')
            ++s;
        snprintf(buf, size, "%s", s);
        size_t len = strlen(buf);
        while (len &&
               (buf[len - 1] == ' ' || buf[len - 1] == '\t' || buf[len - 1] == '\n' ||
                buf[len - 1] == '\r'))
            buf[--len] = 0;
        xmlFree(t);
        return 1;
    }
    return 0;
}

/* OpenSim's numbers, "infinity" and "-infinity" (any case) included. */
static int parse_number(const char *s, double *v)
{
    if (!strcasecmp(s, "infinity") || !strcasecmp(s, "inf")) {
        *v = INFINITY;
        return 1;
    }
    if (!strcasecmp(s, "-infinity") || !strcasecmp(s, "-inf")) {
        *v = -INFINITY;
        return 1;
    }
    char *end = NULL;
    *v = strtod(s, &end);
    return end != s && *end == 0 && isfinite(*v);
}

typedef struct reader {
    const char *path;
    const tlbf_system *sys;
    tlbf_so_reserves *out;
    tlbf_error *err;
} reader;

static int field(reader *rd, const xmlNode *n, const char *name, const char *what, double dflt,
                 double *v)
{
    char buf[128];
    *v = dflt;
    if (!child_text(n, name, buf, sizeof buf)) return TLBF_OK;
    if (parse_number(buf, v)) return TLBF_OK;
    return tlbf_error_set(rd->err, TLBF_EPARSE,
                          "%s:%ld: reserve actuator '%s': <%s> '%s' is not a number", rd->path,
                          (long)xmlGetLineNo(n), what, name, buf);
}

static int disabled(const xmlNode *n)
{
    char buf[32];
    if (child_text(n, "appliesForce", buf, sizeof buf) && !strcasecmp(buf, "false")) return 1;
    return child_text(n, "isDisabled", buf, sizeof buf) && !strcasecmp(buf, "true");
}

static int add_actuator(reader *rd, const xmlNode *n)
{
    xmlChar *attr = xmlGetProp(n, (const xmlChar *)"name");
    char name[256], coord[256];
    snprintf(name, sizeof name, "%s", attr ? (const char *)attr : "");
    xmlFree(attr);
    const long line = (long)xmlGetLineNo(n);
    if (!child_text(n, "coordinate", coord, sizeof coord) || !coord[0])
        return tlbf_error_set(rd->err, TLBF_EPARSE,
                              "%s:%ld: reserve actuator '%s' names no <coordinate>", rd->path, line,
                              name);
    tlbf_so_reserve rv = {0};
    rv.coordinate = tlbf_system_find_coordinate(rd->sys, coord);
    if (rv.coordinate < 0)
        return tlbf_error_set(rd->err, TLBF_EINVAL,
                              "%s:%ld: reserve actuator '%s': the model has no unlocked "
                              "coordinate '%s'",
                              rd->path, line, name, coord);
    int rc = field(rd, n, "optimal_force", name, 1.0, &rv.optimal_force);
    if (!rc) rc = field(rd, n, "min_control", name, -INFINITY, &rv.min_control);
    if (!rc) rc = field(rd, n, "max_control", name, INFINITY, &rv.max_control);
    if (rc) return rc;
    if (!(rv.optimal_force > 0) || !isfinite(rv.optimal_force))
        return tlbf_error_set(rd->err, TLBF_EINVAL,
                              "%s:%ld: reserve actuator '%s': optimal_force %g must be positive",
                              rd->path, line, name, rv.optimal_force);
    if (!(rv.min_control <= rv.max_control))
        return tlbf_error_set(rd->err, TLBF_EINVAL,
                              "%s:%ld: reserve actuator '%s': min_control %g is above "
                              "max_control %g",
                              rd->path, line, name, rv.min_control, rv.max_control);
    rv.name = tlbf_strdup(name[0] ? name : coord);
    tlbf_so_reserve *grown = realloc(rd->out->items, (size_t)(rd->out->count + 1) * sizeof *grown);
    if (!rv.name || !grown) {
        free(rv.name);
        if (grown) rd->out->items = grown;
        return tlbf_error_set(rd->err, TLBF_ENOMEM, "%s: out of memory", rd->path);
    }
    rd->out->items = grown;
    rd->out->items[rd->out->count++] = rv;
    return TLBF_OK;
}

/* Every actuator under <objects> (nested sets included). */
static int walk(reader *rd, const xmlNode *n)
{
    for (const xmlNode *c = n; c; c = c->next) {
        if (c->type != XML_ELEMENT_NODE) continue;
        if (is(c, "CoordinateActuator")) {
            if (disabled(c)) continue;
            int rc = add_actuator(rd, c);
            if (rc) return rc;
            continue;
        }
        if (c->parent && is(c->parent, "objects") && !strstr((const char *)c->name, "Set")) {
            xmlChar *attr = xmlGetProp(c, (const xmlChar *)"name");
            int rc = tlbf_error_set(rd->err, TLBF_EUNSUPPORTED,
                                    "%s:%ld: actuator '%s' is a %s; static optimization takes "
                                    "CoordinateActuator reserves only",
                                    rd->path, (long)xmlGetLineNo(c), attr ? (const char *)attr : "",
                                    (const char *)c->name);
            xmlFree(attr);
            return rc;
        }
        int rc = walk(rd, c->children);
        if (rc) return rc;
    }
    return TLBF_OK;
}

int tlbf_so_reserves_read(const char *path, const tlbf_system *sys, tlbf_so_reserves *out,
                          tlbf_error *err)
{
    memset(out, 0, sizeof *out);
    xmlDoc *doc =
        xmlReadFile(path, NULL, XML_PARSE_NONET | XML_PARSE_NOERROR | XML_PARSE_NOWARNING);
    if (!doc) {
        const xmlError *xe = xmlGetLastError();
        char why[256];
        snprintf(why, sizeof why, "%s", xe && xe->message ? xe->message : "cannot open or parse");
        why[strcspn(why, "\r\n")] = 0; /* libxml2 ends its messages with a newline */
        return tlbf_error_set(err, TLBF_EPARSE, "%s:%d: not a readable XML file: %s", path,
                              xe ? xe->line : 0, why);
    }
    reader rd = {path, sys, out, err};
    int rc = walk(&rd, xmlDocGetRootElement(doc));
    xmlFreeDoc(doc);
    if (!rc && out->count == 0)
        rc = tlbf_error_set(err, TLBF_EINVAL, "%s: no CoordinateActuator in the file", path);
    if (rc) tlbf_so_reserves_free(out);
    return rc;
}
