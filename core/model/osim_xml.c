/* osim_xml.c - the .osim reader's base layer over libxml2: errors and notes
 * with file:line, element and property access, strict decimal numbers,
 * frame algebra, OpenSim 4 component paths and OpenSim functions.
 *
 * Path resolution (OpenSim 4 sockets) and the frame algebra are written here
 * by hand: they are a few lines over the libxml2 tree, and no library
 * offers OpenSim's component-path rules. */
#include "osim_internal.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

char osim_mark_used_node, osim_mark_used_tree;

/* ------------------------------------------------------------ errors */

int osim_fail(osim_ctx *c, xmlNodePtr at, int code, const char *fmt, ...)
{
    char msg[TLBF_ERROR_MESSAGE_SIZE];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    long line = at ? xmlGetLineNo(at) : 0;
    if (line > 0) return tlbf_error_set(c->err, code, "%.400s:%ld: %.600s", c->src, line, msg);
    return tlbf_error_set(c->err, code, "%.400s: %.600s", c->src, msg);
}

int osim_oom(osim_ctx *c)
{
    return tlbf_error_set(c->err, TLBF_ENOMEM, "%s: out of memory", c->src);
}

/* -------------------------------------------------------- XML helpers */

int osim_is_elem(xmlNodePtr n)
{
    return n && n->type == XML_ELEMENT_NODE;
}

const char *osim_tag(xmlNodePtr n)
{
    return (const char *)n->name;
}

int osim_tag_is(xmlNodePtr n, const char *t)
{
    return osim_is_elem(n) && !strcmp(osim_tag(n), t);
}

xmlNodePtr osim_first_elem(xmlNodePtr e)
{
    for (xmlNodePtr k = e ? e->children : NULL; k; k = k->next)
        if (osim_is_elem(k)) return k;
    return NULL;
}

xmlNodePtr osim_next_elem(xmlNodePtr k)
{
    for (k = k ? k->next : NULL; k; k = k->next)
        if (osim_is_elem(k)) return k;
    return NULL;
}

xmlNodePtr osim_child(xmlNodePtr e, const char *name)
{
    for (xmlNodePtr k = osim_first_elem(e); k; k = osim_next_elem(k))
        if (!strcmp(osim_tag(k), name)) return k;
    return NULL;
}

void osim_use(xmlNodePtr n)
{
    if (n && n->_private != USED_TREE) n->_private = USED_NODE;
}

void osim_use_tree(xmlNodePtr n)
{
    if (n) n->_private = USED_TREE;
}

/* The <objects> of a set element (OpenSim's FooSet/objects/...), the set and
 * its <objects> marked used; NULL when set is NULL or has no <objects>. */
xmlNodePtr osim_objects_of(xmlNodePtr set)
{
    osim_use(set);
    xmlNodePtr objs = osim_child(set, "objects");
    osim_use(objs);
    return objs;
}

/* The raw value of attribute `name` when it is one text node (no allocation). */
const char *osim_attr(xmlNodePtr e, const char *name)
{
    for (xmlAttrPtr a = e ? e->properties : NULL; a; a = a->next) {
        if (a->name && !strcmp((const char *)a->name, name)) {
            if (a->children && a->children->type == XML_TEXT_NODE && !a->children->next)
                return (const char *)a->children->content;
            return "";
        }
    }
    return NULL;
}

/* Text of an element: its text and CDATA children, concatenated (entity
 * references are not expanded), with surrounding white space removed.
 * Malloc'd; NULL when out of memory. */
char *osim_text_of(xmlNodePtr e)
{
    size_t len = 0;
    for (xmlNodePtr k = e ? e->children : NULL; k; k = k->next)
        if ((k->type == XML_TEXT_NODE || k->type == XML_CDATA_SECTION_NODE) && k->content)
            len += strlen((const char *)k->content);
    char *s = malloc(len + 1);
    if (!s) return NULL;
    size_t at = 0;
    for (xmlNodePtr k = e ? e->children : NULL; k; k = k->next) {
        if ((k->type == XML_TEXT_NODE || k->type == XML_CDATA_SECTION_NODE) && k->content) {
            size_t n = strlen((const char *)k->content);
            memcpy(s + at, k->content, n);
            at += n;
        }
    }
    s[at] = '\0';
    char *b = s;
    while (*b && isspace((unsigned char)*b))
        ++b;
    char *end = b + strlen(b);
    while (end > b && isspace((unsigned char)end[-1]))
        *--end = '\0';
    if (b != s) memmove(s, b, strlen(b) + 1);
    return s;
}

/* Name of an object: its name attribute, trimmed ("" when absent). */
void osim_name_of(xmlNodePtr e, char *buf, size_t size)
{
    const char *a = osim_attr(e, "name");
    if (!a) a = "";
    while (*a && isspace((unsigned char)*a))
        ++a;
    size_t n = strlen(a);
    while (n > 0 && isspace((unsigned char)a[n - 1]))
        --n;
    if (n >= size) n = size - 1;
    memcpy(buf, a, n);
    buf[n] = '\0';
}

/* Property `name` of object e, or of the <defaults> object of e's class. */
xmlNodePtr osim_prop(osim_ctx *c, xmlNodePtr e, const char *name)
{
    xmlNodePtr p = osim_child(e, name);
    if (!p && c->defaults && e) {
        xmlNodePtr def = osim_child(c->defaults, osim_tag(e));
        if (def) p = osim_child(def, name);
    }
    if (p) osim_use_tree(p);
    return p;
}

/* Length of the decimal number at s: [+-] digits [. digits] [(e|E) [+-]
 * digits], with at least one mantissa digit; 0 when there is none. strtod
 * alone also takes hex ("0x10" would be 16 kg), "inf", "nan", "infinity". */
static size_t decimal_length(const char *s)
{
    size_t i = 0, digits = 0;
    if (s[i] == '+' || s[i] == '-') ++i;
    for (; isdigit((unsigned char)s[i]); ++i)
        ++digits;
    if (s[i] == '.')
        for (++i; isdigit((unsigned char)s[i]); ++i)
            ++digits;
    if (digits == 0) return 0;
    if (s[i] == 'e' || s[i] == 'E') {
        size_t j = i + 1;
        if (s[j] == '+' || s[j] == '-') ++j;
        if (!isdigit((unsigned char)s[j])) return 0;
        while (isdigit((unsigned char)s[j]))
            ++j;
        i = j;
    }
    return i;
}

int osim_parse_numbers(const char *s, double *out, int max, const char **bad)
{
    int n = 0;
    const char *p = s;
    if (bad) *bad = NULL;
    for (;;) {
        while (*p && isspace((unsigned char)*p))
            ++p;
        if (!*p) break;
        const size_t len = decimal_length(p);
        if (len == 0 || (p[len] && !isspace((unsigned char)p[len]))) {
            if (bad) *bad = p;
            return -1;
        }
        if (n >= max) return -1;
        out[n++] = strtod(p, NULL); /* +-HUGE_VAL on overflow: callers test finiteness */
        p += len;
    }
    return n;
}

static int count_tokens(const char *s)
{
    int n = 0;
    for (const char *p = s; *p;) {
        while (*p && isspace((unsigned char)*p))
            ++p;
        if (!*p) break;
        ++n;
        while (*p && !isspace((unsigned char)*p))
            ++p;
    }
    return n;
}

/* The white-space delimited token at t, for messages. */
static void token_at(const char *t, char *buf, size_t size)
{
    size_t n = 0;
    while (t[n] && !isspace((unsigned char)t[n]) && n + 1 < size)
        ++n;
    memcpy(buf, t, n);
    buf[n] = '\0';
}

/* "<p> of <owner> 'name'" naming the property in messages. */
static void describe_property(xmlNodePtr owner, xmlNodePtr p, char *buf, size_t size)
{
    char on[128];
    if (!owner) {
        snprintf(buf, size, "<%s>", osim_tag(p));
        return;
    }
    osim_name_of(owner, on, sizeof on);
    if (on[0])
        snprintf(buf, size, "<%s> of <%s> '%s'", osim_tag(p), osim_tag(owner), on);
    else
        snprintf(buf, size, "<%s> of <%s>", osim_tag(p), osim_tag(owner));
}

/* Parse the numbers of property p (of element owner, may be NULL) into
 * v[0..max); the count in *n. Errors name the property and the bad token. */
static int property_numbers(osim_ctx *c, xmlNodePtr owner, xmlNodePtr p, double *v, int max, int *n)
{
    char *s = osim_text_of(p);
    if (!s) return osim_oom(c);
    const char *bad = NULL;
    *n = osim_parse_numbers(s, v, max, &bad);
    int rc = 0;
    char what[400];
    describe_property(owner, p, what, sizeof what);
    if (bad) {
        char tok[48];
        token_at(bad, tok, sizeof tok);
        rc = osim_fail(c, p, TLBF_EPARSE, "%s is '%.80s': '%s' is not a decimal number", what, s,
                       tok);
    }
    for (int i = 0; !rc && i < *n; ++i)
        if (!isfinite(v[i]))
            rc = osim_fail(c, p, TLBF_ENUMERIC, "%s is '%.80s': not a finite number", what, s);
    free(s);
    return rc;
}

/* Exactly n finite numbers from element p. */
static int numbers_exact(osim_ctx *c, xmlNodePtr owner, xmlNodePtr p, double *v, int n)
{
    double tmp[16];
    int k = 0;
    int rc = property_numbers(c, owner, p, tmp, 16, &k);
    if (rc) return rc;
    if (k != n) {
        char *t = osim_text_of(p);
        char what[400];
        describe_property(owner, p, what, sizeof what);
        rc = osim_fail(c, p, TLBF_EPARSE, "%s is '%.60s'; it needs %d number%s", what, t ? t : "",
                       n, n == 1 ? "" : "s");
        free(t);
        return rc;
    }
    memcpy(v, tmp, (size_t)n * sizeof *v);
    return 0;
}

int osim_get_numbers_at(osim_ctx *c, xmlNodePtr owner, xmlNodePtr p, double *v, int max, int *n)
{
    return property_numbers(c, owner, p, v, max, n);
}

/* Optional numeric property: leaves v untouched when absent; *found set. */
int osim_get_numbers(osim_ctx *c, xmlNodePtr e, const char *name, double *v, int n, int *found)
{
    xmlNodePtr p = osim_prop(c, e, name);
    if (found) *found = p != NULL;
    if (!p) return 0;
    return numbers_exact(c, e, p, v, n);
}

int osim_get_required(osim_ctx *c, xmlNodePtr e, const char *name, double *v, int n)
{
    int found = 0;
    int rc = osim_get_numbers(c, e, name, v, n, &found);
    if (rc) return rc;
    if (!found) {
        char nm[128];
        osim_name_of(e, nm, sizeof nm);
        return osim_fail(c, e, TLBF_EPARSE, "<%s> '%s' has no <%s>", osim_tag(e), nm, name);
    }
    return 0;
}

/* A variable-length array of finite numbers (spline knots, coefficients). */
static int get_array(osim_ctx *c, xmlNodePtr p, double **out, int *n)
{
    char *s = osim_text_of(p);
    if (!s) return osim_oom(c);
    int k = count_tokens(s);
    free(s);
    double *v = malloc((size_t)(k > 0 ? k : 1) * sizeof *v);
    if (!v) return osim_oom(c);
    int got = 0;
    int rc =
        property_numbers(c, p->parent && osim_is_elem(p->parent) ? p->parent : NULL, p, v, k, &got);
    if (rc) {
        free(v);
        return rc;
    }
    *out = v;
    *n = got;
    return 0;
}

/* Optional boolean property ("true"/"false", any case, or 1/0). */
int osim_get_bool(osim_ctx *c, xmlNodePtr e, const char *name, int *v, int *found)
{
    xmlNodePtr p = osim_prop(c, e, name);
    if (found) *found = p != NULL;
    if (!p) return 0;
    char *s = osim_text_of(p);
    if (!s) return osim_oom(c);
    int rc = 0;
    char low[8] = {0};
    size_t n = strlen(s);
    for (size_t i = 0; i < n && i < sizeof low - 1; ++i)
        low[i] = (char)tolower((unsigned char)s[i]);
    if (n < sizeof low && (!strcmp(low, "true") || !strcmp(low, "1")))
        *v = 1;
    else if (n < sizeof low && (!strcmp(low, "false") || !strcmp(low, "0")))
        *v = 0;
    else
        rc = osim_fail(c, p, TLBF_EPARSE, "<%s>: '%s' is not true or false", name, s);
    free(s);
    return rc;
}

/* Optional string property, trimmed, into buf. */
int osim_get_string(osim_ctx *c, xmlNodePtr e, const char *name, char *buf, size_t size, int *found)
{
    xmlNodePtr p = osim_prop(c, e, name);
    if (found) *found = p != NULL;
    buf[0] = '\0';
    if (!p) return 0;
    char *s = osim_text_of(p);
    if (!s) return osim_oom(c);
    if (strlen(s) >= size) {
        free(s);
        return osim_fail(c, p, TLBF_EPARSE, "<%s>: value too long", name);
    }
    memcpy(buf, s, strlen(s) + 1);
    free(s);
    return 0;
}

/* ----------------------------------------------------------------- notes */

int osim_add_note(osim_ctx *c, const char *key, xmlNodePtr at, const char *fmt, ...)
{
    for (int i = 0; i < c->n_notes; ++i) {
        if (!strcmp(c->notes[i].key, key)) {
            c->notes[i].count++;
            return 0;
        }
    }
    if (tlbf_array_reserve((void **)&c->notes, &c->cap_notes, c->n_notes + 1, sizeof *c->notes))
        return osim_oom(c);
    char msg[700], full[1200];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    long line = at ? xmlGetLineNo(at) : 0;
    if (line > 0)
        snprintf(full, sizeof full, "%.400s:%ld: %s", c->src, line, msg);
    else
        snprintf(full, sizeof full, "%.400s: %s", c->src, msg);
    note_kind *k = &c->notes[c->n_notes];
    k->key = tlbf_strdup(key);
    k->text = tlbf_strdup(full);
    k->count = 1;
    if (!k->key || !k->text) {
        free(k->key);
        free(k->text);
        k->key = k->text = NULL;
        return osim_oom(c);
    }
    c->n_notes++;
    return 0;
}

void osim_free_note_kinds(osim_ctx *c)
{
    for (int i = 0; i < c->n_notes; ++i) {
        free(c->notes[i].key);
        free(c->notes[i].text);
    }
    free(c->notes);
    c->notes = NULL;
    c->n_notes = c->cap_notes = 0;
}

/* ------------------------------------------------------ model building */

int osim_is_identity_frame(const tlbf_frame_desc *f)
{
    for (int i = 0; i < 3; ++i)
        if (f->translation[i] != 0.0 || f->rotation_xyz[i] != 0.0) return 0;
    return 1;
}

/* Body-fixed X-Y-Z angles of a rotation matrix (column-major). */
static void xyz_from_rotation(const double R[9], double a[3])
{
#define RR(i, j) R[(i) + 3 * (j)]
    double s = RR(0, 2);
    if (s > 1.0) s = 1.0;
    if (s < -1.0) s = -1.0;
    a[1] = asin(s);
    if (fabs(s) < 1.0 - 1e-12) {
        a[0] = atan2(-RR(1, 2), RR(2, 2));
        a[2] = atan2(-RR(0, 1), RR(0, 0));
    } else { /* gimbal lock: put the whole x-z rotation into x */
        a[0] = atan2(RR(2, 1), RR(1, 1));
        a[2] = 0.0;
    }
#undef RR
}

/* out = outer * inner (inner's frame given in outer's frame). */
void osim_compose(const tlbf_frame_desc *outer, const tlbf_frame_desc *inner, tlbf_frame_desc *out)
{
    if (osim_is_identity_frame(outer)) {
        *out = *inner;
        return;
    }
    if (osim_is_identity_frame(inner)) {
        *out = *outer;
        return;
    }
    double Ro[9], Ri[9], R[9], t[3];
    tlbf_rotation_from_xyz(outer->rotation_xyz, Ro);
    tlbf_rotation_from_xyz(inner->rotation_xyz, Ri);
    tlbf_mat3_mul(Ro, Ri, R);
    for (int i = 0; i < 3; ++i) {
        t[i] = outer->translation[i];
        for (int k = 0; k < 3; ++k)
            t[i] += Ro[i + 3 * k] * inner->translation[k];
    }
    memcpy(out->translation, t, sizeof t);
    xyz_from_rotation(R, out->rotation_xyz);
}

/* p_body = frame * p */
void osim_frame_apply(const tlbf_frame_desc *f, const double p[3], double out[3])
{
    double R[9];
    tlbf_rotation_from_xyz(f->rotation_xyz, R);
    double r[3];
    for (int i = 0; i < 3; ++i) {
        r[i] = f->translation[i];
        for (int k = 0; k < 3; ++k)
            r[i] += R[i + 3 * k] * p[k];
    }
    memcpy(out, r, sizeof r);
}

/* ------------------------------------------ OpenSim 4 component paths */

/* Name a component answers to in a path: its name attribute, or for an
 * unnamed Set its default name (BodySet -> "bodyset"). */
static int component_name(xmlNodePtr e, char *buf, size_t size)
{
    if (!osim_is_elem(e)) return 0;
    const char *a = osim_attr(e, "name");
    if (a) {
        snprintf(buf, size, "%s", a);
        return 1;
    }
    const char *t = osim_tag(e);
    size_t n = strlen(t);
    if (n > 3 && !strcmp(t + n - 3, "Set") && isupper((unsigned char)t[0])) {
        size_t i;
        for (i = 0; i < n && i + 1 < size; ++i)
            buf[i] = (char)tolower((unsigned char)t[i]);
        buf[i] = '\0';
        return 1;
    }
    return 0;
}

static int is_component(xmlNodePtr e)
{
    char b[8];
    return osim_is_elem(e) && isupper((unsigned char)osim_tag(e)[0]) &&
        component_name(e, b, sizeof b);
}

/* Subcomponent of e named `name`: searched below e without descending into
 * other components (property wrappers such as <objects>, <frames> are
 * transparent). */
static xmlNodePtr find_sub(xmlNodePtr e, const char *name, int depth)
{
    if (depth > 64) return NULL;
    for (xmlNodePtr k = osim_first_elem(e); k; k = osim_next_elem(k)) {
        char nm[256];
        if (is_component(k)) {
            if (component_name(k, nm, sizeof nm) && !strcmp(nm, name)) return k;
        } else {
            xmlNodePtr r = find_sub(k, name, depth + 1);
            if (r) return r;
        }
    }
    return NULL;
}

static xmlNodePtr owner_of(osim_ctx *c, xmlNodePtr e)
{
    for (xmlNodePtr p = e ? e->parent : NULL; p && p != (xmlNodePtr)c->doc; p = p->parent) {
        if (p == c->model) return p;
        if (is_component(p)) return p;
    }
    return NULL;
}

/* Resolve an OpenSim component path relative to component `from`. */
static xmlNodePtr resolve_path(osim_ctx *c, xmlNodePtr from, const char *path)
{
    xmlNodePtr cur = from;
    const char *p = path;
    if (*p == '/') {
        cur = c->model;
        ++p;
    }
    while (*p && cur) {
        const char *slash = strchr(p, '/');
        size_t n = slash ? (size_t)(slash - p) : strlen(p);
        char seg[256];
        if (n >= sizeof seg) return NULL;
        memcpy(seg, p, n);
        seg[n] = '\0';
        if (n == 0 || !strcmp(seg, ".")) {
            /* stay */
        } else if (!strcmp(seg, "..")) {
            cur = owner_of(c, cur);
        } else {
            cur = find_sub(cur, seg, 0);
        }
        p += n;
        if (*p == '/') ++p;
    }
    return cur;
}

static int body_of_elem(osim_ctx *c, xmlNodePtr e)
{
    for (int i = 0; i < c->d->n_bodies; ++i)
        if (c->body_elem[i] == e) return i;
    return -1;
}

/* The body and the frame-in-body of the physical frame at element e. */
static int frame_of_elem(osim_ctx *c, xmlNodePtr e, xmlNodePtr at, int depth, int *body,
                         tlbf_frame_desc *f);

int osim_frame_of_path(osim_ctx *c, xmlNodePtr from, xmlNodePtr at, const char *path, int depth,
                       int *body, tlbf_frame_desc *f)
{
    if (!path[0]) return osim_fail(c, at, TLBF_EINVAL, "<%s>: empty frame path", osim_tag(at));
    xmlNodePtr t = resolve_path(c, from, path);
    if (!t) return osim_fail(c, at, TLBF_EINVAL, "<%s>: frame '%s' not found", osim_tag(at), path);
    return frame_of_elem(c, t, at, depth, body, f);
}

static int frame_of_elem(osim_ctx *c, xmlNodePtr e, xmlNodePtr at, int depth, int *body,
                         tlbf_frame_desc *f)
{
    memset(f, 0, sizeof *f);
    if (depth > 32)
        return osim_fail(c, at, TLBF_EINVAL,
                         "frame offsets nest too deeply (a cycle of offset frames?)");
    int b = body_of_elem(c, e);
    if (b >= 0) {
        *body = b;
        return 0;
    }
    if (osim_tag_is(e, "PhysicalOffsetFrame")) {
        osim_use(e);
        char path[512];
        int found = 0, rc;
        if ((rc = osim_get_string(c, e, "socket_parent", path, sizeof path, &found))) return rc;
        if (!found &&
            (rc = osim_get_string(c, e, "socket_parent_frame", path, sizeof path, &found)))
            return rc;
        if (!found)
            return osim_fail(c, e, TLBF_EINVAL, "PhysicalOffsetFrame '%s' has no socket_parent",
                             osim_attr(e, "name") ? osim_attr(e, "name") : "");
        tlbf_frame_desc parent, own;
        memset(&own, 0, sizeof own);
        if ((rc = osim_frame_of_path(c, e, e, path, depth + 1, body, &parent))) return rc;
        if ((rc = osim_get_numbers(c, e, "translation", own.translation, 3, NULL)) ||
            (rc = osim_get_numbers(c, e, "orientation", own.rotation_xyz, 3, NULL)))
            return rc;
        osim_compose(&parent, &own, f);
        return 0;
    }
    char nm[128];
    osim_name_of(e, nm, sizeof nm);
    return osim_fail(c, at, TLBF_EINVAL, "<%s>: '%s' is a <%s>, not a body or offset frame",
                     osim_tag(at), nm, osim_tag(e));
}

/* ----------------------------------------------------------- functions */

static int is_function_tag(const char *t)
{
    static const char *const names[] = {"Constant",
                                        "LinearFunction",
                                        "NaturalCubicSpline",
                                        "natCubicSpline",
                                        "SimmSpline",
                                        "PiecewiseLinearFunction",
                                        "PolynomialFunction",
                                        "MultiplierFunction",
                                        "GCVSpline",
                                        "StepFunction",
                                        "Sine",
                                        "PiecewiseConstantFunction",
                                        "FunctionAdapter",
                                        "MultivariatePolynomialFunction",
                                        "ExpressionBasedFunction",
                                        "LinearFunctionOld"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; ++i)
        if (!strcmp(t, names[i])) return 1;
    return 0;
}

/* The function element of property `pname` of e: either a wrapper
 * <pname><Class>...</Class></pname> (OpenSim <= 3) or <Class name="pname">
 * (OpenSim 4); also looked up in <defaults>. */
xmlNodePtr osim_function_elem(osim_ctx *c, xmlNodePtr e, const char *pname, int *err_rc)
{
    *err_rc = 0;
    for (int pass = 0; pass < 2; ++pass) {
        xmlNodePtr holder = e;
        if (pass == 1) {
            holder = c->defaults && e ? osim_child(c->defaults, osim_tag(e)) : NULL;
            if (!holder) break;
        }
        xmlNodePtr w = osim_child(holder, pname);
        if (w) {
            osim_use(w);
            xmlNodePtr f = osim_first_elem(w);
            if (!f) {
                *err_rc = osim_fail(c, w, TLBF_EINVAL, "<%s> holds no function", pname);
                return NULL;
            }
            if (osim_next_elem(f)) {
                *err_rc = osim_fail(c, w, TLBF_EINVAL, "<%s> holds more than one function", pname);
                return NULL;
            }
            return f;
        }
        for (xmlNodePtr k = osim_first_elem(holder); k; k = osim_next_elem(k)) {
            const char *nm = osim_attr(k, "name");
            if (nm && !strcmp(nm, pname) && is_function_tag(osim_tag(k))) return k;
        }
    }
    return NULL;
}

static int knots(osim_ctx *c, xmlNodePtr fe, tlbf_function *f)
{
    xmlNodePtr xe = osim_prop(c, fe, "x"), ye = osim_prop(c, fe, "y");
    if (!xe || !ye) return osim_fail(c, fe, TLBF_EINVAL, "<%s> needs <x> and <y>", osim_tag(fe));
    int nx = 0, ny = 0, rc;
    if ((rc = get_array(c, xe, &f->x, &nx))) return rc;
    if ((rc = get_array(c, ye, &f->y, &ny))) return rc;
    if (nx != ny)
        return osim_fail(c, fe, TLBF_EINVAL, "<%s>: %d x values but %d y values", osim_tag(fe), nx,
                         ny);
    if (nx < 1) return osim_fail(c, fe, TLBF_EINVAL, "<%s>: no knots", osim_tag(fe));
    f->n = nx;
    return 0;
}

/* Read the function at element fe, taking n_args arguments, into f (which
 * must be zeroed). On failure f may hold arrays: the caller frees it. */
int osim_parse_function(osim_ctx *c, xmlNodePtr fe, int n_args, tlbf_function *f, int depth)
{
    int rc;
    const char *t = osim_tag(fe);
    osim_use(fe);
    if (depth > 16) return osim_fail(c, fe, TLBF_EINVAL, "functions nest too deeply");
    memset(f, 0, sizeof *f);
    f->scale = 1.0;
    f->n_args = n_args;
    if (!strcmp(t, "Constant")) {
        double v = 0.0;
        if ((rc = osim_get_numbers(c, fe, "value", &v, 1, NULL))) return rc;
        f->type = TLBF_FN_CONSTANT;
        f->n = 1;
        if (!(f->c = malloc(sizeof *f->c))) return osim_oom(c);
        f->c[0] = v;
    } else if (!strcmp(t, "LinearFunction")) {
        xmlNodePtr ce = osim_prop(c, fe, "coefficients");
        f->type = TLBF_FN_LINEAR;
        if (!ce) {
            /* OpenSim's default LinearFunction: slope 1, intercept 0 */
            if (n_args != 1)
                return osim_fail(c, fe, TLBF_EINVAL,
                                 "LinearFunction without coefficients needs one argument, has %d",
                                 n_args);
            if (!(f->c = malloc(2 * sizeof *f->c))) return osim_oom(c);
            f->c[0] = 1.0;
            f->c[1] = 0.0;
            f->n = 2;
        } else {
            int n = 0;
            if ((rc = get_array(c, ce, &f->c, &n))) return rc;
            f->n = n;
            if (n != n_args + 1)
                return osim_fail(c, ce, TLBF_EINVAL,
                                 "LinearFunction of %d coordinate%s needs %d coefficients "
                                 "(slopes, then intercept), has %d",
                                 n_args, n_args == 1 ? "" : "s", n_args + 1, n);
        }
    } else if (!strcmp(t, "NaturalCubicSpline") || !strcmp(t, "natCubicSpline") ||
               !strcmp(t, "SimmSpline") || !strcmp(t, "PiecewiseLinearFunction")) {
        /* OpenSim 4 reads the old NaturalCubicSpline (and natCubicSpline)
         * as SimmSpline: "the old NaturalCubicSpline wasn't a natural cubic
         * spline" (RegisterTypes_osimCommon.cpp). Same here, so the numbers
         * match OpenSim's (up to 0.011 rad on Holzbaur's wrist coupler). */
        f->type =
            !strcmp(t, "PiecewiseLinearFunction") ? TLBF_FN_PIECEWISE_LINEAR : TLBF_FN_SIMM_SPLINE;
        if (n_args != 1)
            return osim_fail(c, fe, TLBF_EINVAL,
                             "<%s> is a function of one coordinate, used with %d", t, n_args);
        if ((rc = knots(c, fe, f))) return rc;
    } else if (!strcmp(t, "PolynomialFunction")) {
        xmlNodePtr ce = osim_prop(c, fe, "coefficients");
        if (!ce) return osim_fail(c, fe, TLBF_EINVAL, "PolynomialFunction has no <coefficients>");
        if (n_args != 1)
            return osim_fail(c, fe, TLBF_EINVAL,
                             "PolynomialFunction is a function of one coordinate, used with %d",
                             n_args);
        int n = 0;
        if ((rc = get_array(c, ce, &f->c, &n))) return rc;
        if (n < 1) return osim_fail(c, ce, TLBF_EINVAL, "PolynomialFunction has no coefficients");
        /* OpenSim (SimTK::Function::Polynomial) lists the highest power first */
        for (int i = 0; i < n / 2; ++i) {
            double tmp = f->c[i];
            f->c[i] = f->c[n - 1 - i];
            f->c[n - 1 - i] = tmp;
        }
        f->type = TLBF_FN_POLYNOMIAL;
        f->n = n;
    } else if (!strcmp(t, "MultiplierFunction")) {
        double s = 1.0;
        if ((rc = osim_get_numbers(c, fe, "scale", &s, 1, NULL))) return rc;
        xmlNodePtr inner = osim_function_elem(c, fe, "function", &rc);
        if (rc) return rc;
        if (!inner)
            return osim_fail(c, fe, TLBF_EINVAL, "MultiplierFunction has no inner <function>");
        if ((rc = osim_parse_function(c, inner, n_args, f, depth + 1))) return rc;
        f->scale *= s;
        return 0; /* inner already prepared */
    } else {
        return osim_fail(
            c, fe, TLBF_EUNSUPPORTED,
            "function type <%s> is not supported (supported: Constant, LinearFunction, "
            "NaturalCubicSpline, SimmSpline, PiecewiseLinearFunction, "
            "PolynomialFunction, MultiplierFunction)",
            t);
    }
    tlbf_error e2;
    tlbf_error_clear(&e2);
    if (tlbf_function_prepare(f, &e2) != TLBF_OK)
        return osim_fail(c, fe, e2.code ? e2.code : TLBF_EINVAL, "<%s>: %s", t, e2.message);
    return 0;
}

/* Function property `pname` of e into f; *found = 0 when absent. */
int osim_get_function(osim_ctx *c, xmlNodePtr e, const char *pname, int n_args, tlbf_function *f,
                      int *found)
{
    int rc = 0;
    xmlNodePtr fe = osim_function_elem(c, e, pname, &rc);
    *found = fe != NULL;
    if (rc || !fe) return rc;
    rc = osim_parse_function(c, fe, n_args, f, 0);
    if (rc) tlbf_function_free(f);
    return rc;
}

/* Add a constant to a function's value (exact for every supported type,
 * all being linear in their y data). */
int osim_function_shift(tlbf_function *f, double t)
{
    if (t == 0.0) return 0;
    if (f->scale == 0.0) return -1;
    double s = t / f->scale;
    switch (f->type) {
    case TLBF_FN_CONSTANT: f->c[0] += s; break;
    case TLBF_FN_LINEAR: f->c[f->n_args] += s; break;
    case TLBF_FN_POLYNOMIAL: f->c[0] += s; break;
    default:
        for (int i = 0; i < f->n; ++i)
            f->y[i] += s;
        break;
    }
    return tlbf_function_prepare(f, NULL) == TLBF_OK ? 0 : -1;
}
