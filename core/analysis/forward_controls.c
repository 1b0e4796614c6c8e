/* forward_controls.c - excitations as OpenSim's ControlSet of ControlLinear
 * curves, read from a controls .xml or a storage file (docs/forward.md).
 * libxml2 parses the XML; the piecewise-linear evaluation is OpenSim's
 * ControlLinear::getControlValue, hand-written as no library offers it. */
#include "tlbf_analysis.h"
#include "tlbf_io.h"

#include <libxml/parser.h>
#include <libxml/tree.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void tlbf_controls_free(tlbf_controls *c)
{
    if (!c) return;
    for (int i = 0; i < c->n; ++i) {
        free(c->names ? c->names[i] : NULL);
        free(c->t ? c->t[i] : NULL);
        free(c->value ? c->value[i] : NULL);
    }
    free(c->names);
    free(c->t);
    free(c->value);
    free(c->n_nodes);
    free(c->use_steps);
    free(c->extrapolate);
    free(c->source);
    memset(c, 0, sizeof *c);
}

/* Room for n controls (zeroed). */
static int controls_alloc(tlbf_controls *c, int n, const char *path, tlbf_error *err)
{
    memset(c, 0, sizeof *c);
    size_t k = n > 0 ? (size_t)n : 1;
    c->names = calloc(k, sizeof *c->names);
    c->t = calloc(k, sizeof *c->t);
    c->value = calloc(k, sizeof *c->value);
    c->n_nodes = calloc(k, sizeof *c->n_nodes);
    c->use_steps = calloc(k, sizeof *c->use_steps);
    c->extrapolate = calloc(k, sizeof *c->extrapolate);
    c->source = tlbf_strdup(path);
    c->n = n;
    if (!c->names || !c->t || !c->value || !c->n_nodes || !c->use_steps || !c->extrapolate ||
        !c->source) {
        tlbf_controls_free(c);
        return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory reading the controls", path);
    }
    return 0;
}

/* The muscle's name: OpenSim names a muscle's control "M.excitation". */
static char *control_name(const char *label)
{
    char *s = tlbf_strdup(label);
    if (!s) return NULL;
    size_t n = strlen(s), k = strlen(".excitation");
    if (n > k && strcmp(s + n - k, ".excitation") == 0) s[n - k] = '\0';
    return s;
}

int tlbf_controls_find(const tlbf_controls *c, const char *name)
{
    for (int i = 0; c && name && i < c->n; ++i)
        if (strcmp(c->names[i], name) == 0) return i;
    return -1;
}

static double line_through(double t1, double v1, double t2, double v2, double t)
{
    return t2 == t1 ? v1 : v1 + (v2 - v1) * (t - t1) / (t2 - t1);
}

double tlbf_controls_value(const tlbf_controls *c, int i, double t)
{
    const int n = c->n_nodes[i];
    const double *x = c->t[i], *v = c->value[i];
    if (n <= 0) return NAN;
    if (n == 1) return v[0];
    if (t < x[0]) return c->extrapolate[i] ? line_through(x[0], v[0], x[1], v[1], t) : v[0];
    if (t >= x[n - 1])
        return c->extrapolate[i] && t > x[n - 1]
            ? line_through(x[n - 2], v[n - 2], x[n - 1], v[n - 1], t)
            : v[n - 1];
    int lo = 0, hi = n - 1; /* x[lo] <= t < x[hi] */
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (x[mid] <= t)
            lo = mid;
        else
            hi = mid;
    }
    if (t == x[lo]) return v[lo];
    return c->use_steps[i] ? v[hi] : line_through(x[lo], v[lo], x[hi], v[hi], t);
}

/* ----------------------------------------------------------- storage */

static int read_storage(const char *path, tlbf_controls *c, tlbf_error *err)
{
    tlbf_table tab;
    memset(&tab, 0, sizeof tab);
    int rc = tlbf_table_read(path, &tab, err);
    if (rc) return rc;
    if (tab.n_rows < 1 || tab.n_cols < 1) {
        tlbf_table_free(&tab);
        return tlbf_error_set(err, TLBF_EPARSE, "%s: the controls file has no %s", path,
                              tab.n_rows < 1 ? "rows" : "control columns");
    }
    rc = controls_alloc(c, tab.n_cols, path, err);
    for (int i = 0; !rc && i < tab.n_cols; ++i) {
        c->names[i] = control_name(tab.labels[i]);
        c->t[i] = malloc((size_t)tab.n_rows * sizeof(double));
        c->value[i] = malloc((size_t)tab.n_rows * sizeof(double));
        if (!c->names[i] || !c->t[i] || !c->value[i]) {
            rc = tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory reading the controls", path);
            break;
        }
        c->n_nodes[i] = tab.n_rows;
        c->extrapolate[i] = 1;
        for (int r = 0; r < tab.n_rows; ++r) {
            c->t[i][r] = tab.time[r];
            c->value[i][r] = tab.data[(size_t)r * tab.n_cols + i];
        }
    }
    tlbf_table_free(&tab);
    if (rc) tlbf_controls_free(c);
    return rc;
}

/* ---------------------------------------------------------------- xml */

static xmlNode *child(xmlNode *n, const char *name)
{
    for (xmlNode *k = n ? n->children : NULL; k; k = k->next)
        if (k->type == XML_ELEMENT_NODE && strcmp((const char *)k->name, name) == 0) return k;
    return NULL;
}

/* A number element's text (whitespace around it allowed). */
static int number_of(const char *path, xmlNode *n, const char *what, double *out, tlbf_error *err)
{
    xmlChar *text = xmlNodeGetContent(n);
    char *end = NULL;
    double v = text ? strtod((const char *)text, &end) : NAN;
    while (end && (*end == ' ' || *end == '\t' || *end == '\n' || *end == '\r'))
        ++end;
    int ok = text && end != (const char *)text && end && *end == '\0' && isfinite(v);
    int rc = ok ? 0
                : tlbf_error_set(err, TLBF_EPARSE, "%s:%ld: %s '%s' is not a finite number", path,
                                 (long)xmlGetLineNo(n), what, text ? (const char *)text : "");
    xmlFree(text);
    *out = v;
    return rc;
}

static int flag_of(xmlNode *n, int def)
{
    if (!n) return def;
    xmlChar *text = xmlNodeGetContent(n);
    int v = def;
    if (text) v = strstr((const char *)text, "true") != NULL;
    xmlFree(text);
    return v;
}

static int count_controls(xmlNode *n)
{
    int k = 0;
    for (; n; n = n->next) {
        if (n->type != XML_ELEMENT_NODE) continue;
        if (strcmp((const char *)n->name, "ControlLinear") == 0)
            ++k;
        else
            k += count_controls(n->children);
    }
    return k;
}

/* One <ControlLinear>: name, flags and its x_nodes. */
static int read_control(const char *path, xmlNode *cl, tlbf_controls *c, int i, tlbf_error *err)
{
    xmlChar *name = xmlGetProp(cl, (const xmlChar *)"name");
    const long line = (long)xmlGetLineNo(cl);
    if (!name || !name[0]) {
        xmlFree(name);
        return tlbf_error_set(err, TLBF_EPARSE, "%s:%ld: a ControlLinear without a name", path,
                              line);
    }
    c->names[i] = control_name((const char *)name);
    xmlFree(name);
    if (!c->names[i]) return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", path);
    c->use_steps[i] = flag_of(child(cl, "use_steps"), 0);
    c->extrapolate[i] = flag_of(child(cl, "extrapolate"), 1);
    xmlNode *nodes = child(cl, "x_nodes");
    int n = 0;
    for (xmlNode *k = nodes ? nodes->children : NULL; k; k = k->next)
        n += k->type == XML_ELEMENT_NODE && strcmp((const char *)k->name, "ControlLinearNode") == 0;
    if (n == 0)
        return tlbf_error_set(err, TLBF_EPARSE, "%s:%ld: control '%s' has no x_nodes", path, line,
                              c->names[i]);
    c->t[i] = malloc((size_t)n * sizeof(double));
    c->value[i] = malloc((size_t)n * sizeof(double));
    if (!c->t[i] || !c->value[i])
        return tlbf_error_set(err, TLBF_ENOMEM, "%s: out of memory", path);
    int j = 0;
    for (xmlNode *k = nodes->children; k; k = k->next) {
        if (k->type != XML_ELEMENT_NODE || strcmp((const char *)k->name, "ControlLinearNode"))
            continue;
        xmlNode *t = child(k, "t"), *v = child(k, "value");
        if (!t || !v)
            return tlbf_error_set(err, TLBF_EPARSE, "%s:%ld: a node of control '%s' lacks its <%s>",
                                  path, (long)xmlGetLineNo(k), c->names[i], t ? "value" : "t");
        int rc = number_of(path, t, "node time", &c->t[i][j], err);
        if (!rc) rc = number_of(path, v, "node value", &c->value[i][j], err);
        if (rc) return rc;
        if (j > 0 && !(c->t[i][j] > c->t[i][j - 1]))
            return tlbf_error_set(err, TLBF_EPARSE,
                                  "%s:%ld: the node times of control '%s' must increase (%g "
                                  "follows %g)",
                                  path, (long)xmlGetLineNo(k), c->names[i], c->t[i][j],
                                  c->t[i][j - 1]);
        c->n_nodes[i] = ++j;
    }
    return 0;
}

static int fill_controls(const char *path, xmlNode *n, tlbf_controls *c, int *i, tlbf_error *err)
{
    for (; n; n = n->next) {
        if (n->type != XML_ELEMENT_NODE) continue;
        int rc = strcmp((const char *)n->name, "ControlLinear") == 0
            ? read_control(path, n, c, (*i)++, err)
            : fill_controls(path, n->children, c, i, err);
        if (rc) return rc;
    }
    return 0;
}

static int read_xml(const char *path, tlbf_controls *c, tlbf_error *err)
{
    FILE *f = fopen(path, "rb");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot open the controls file", path);
    fclose(f);
    xmlDoc *doc =
        xmlReadFile(path, NULL, XML_PARSE_NONET | XML_PARSE_NOERROR | XML_PARSE_NOWARNING);
    if (!doc) {
        const xmlError *e = xmlGetLastError();
        char why[160] = "malformed XML";
        if (e && e->message) snprintf(why, sizeof why, "%s", e->message);
        why[strcspn(why, "\n")] = '\0';
        return tlbf_error_set(err, TLBF_EPARSE, "%s:%d: not a readable XML controls file (%s)",
                              path, e ? e->line : 0, why);
    }
    xmlNode *root = xmlDocGetRootElement(doc);
    int n = count_controls(root), i = 0;
    int rc = n > 0 ? controls_alloc(c, n, path, err)
                   : tlbf_error_set(err, TLBF_EPARSE,
                                    "%s: no <ControlLinear> controls in this file (a ControlSet "
                                    "of ControlLinear is what OpenSim's tools write)",
                                    path);
    if (!rc) rc = fill_controls(path, root, c, &i, err);
    for (int a = 0; !rc && a < n; ++a)
        for (int b = a + 1; !rc && b < n; ++b)
            if (strcmp(c->names[a], c->names[b]) == 0)
                rc = tlbf_error_set(err, TLBF_EPARSE, "%s: control '%s' is given twice", path,
                                    c->names[a]);
    if (rc && n > 0) tlbf_controls_free(c);
    xmlFreeDoc(doc);
    return rc;
}

int tlbf_controls_read(const char *path, tlbf_controls *c, tlbf_error *err)
{
    if (!path || !c) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_controls_read: NULL argument");
    memset(c, 0, sizeof *c);
    size_t n = strlen(path);
    if (n > 4 && strcmp(path + n - 4, ".xml") == 0) return read_xml(path, c, err);
    return read_storage(path, c, err);
}
