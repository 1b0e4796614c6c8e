/* osim_reader.c - OpenSim .osim models (document versions 10902 .. 40000)
 * into a tlbf_model_desc, through libxml2.
 *
 * Two generations of the format are read:
 *  - OpenSim 4 (Version >= 40000): <Ground>, <JointSet> whose joints name
 *    their frames by socket paths (socket_parent_frame, socket_child_frame)
 *    that usually point at PhysicalOffsetFrames owned by the joint;
 *  - OpenSim 1.9 - 3.3 (10902, 20xxx, 30000): each joint lives inside its
 *    child <Body> with parent_body, location_in_parent, orientation_in_parent,
 *    location, orientation; <defaults> blocks supply property values for
 *    objects of a class that omit them.
 *
 * Completeness: every element the reader uses is marked (libxml2's per-node
 * _private field); after reading, one walk over the document reports every
 * unmarked element as a note ("file:line: <MarkerSet> ignored (...)"), one
 * note per kind of element. Purely cosmetic properties (colours, display
 * flags, groups) are skipped silently. Elements that would change the
 * dynamics if dropped or mis-built (unsupported joints, functions,
 * constraints, wrap objects, prescribed coordinates, reversed joints,
 * non-SI units) are errors. With opt->strict the notes become errors too.
 *
 * The reader checks references, topology and functions, but does not call
 * tlbf_model_desc_validate: OpenSim files legitimately hold massless bodies
 * (upper_limb.osim has no inertial data at all), and whether a model can be
 * simulated is for the caller to decide (validate, or the compiler).
 *
 * Path resolution (OpenSim 4 sockets) and the frame algebra are written here
 * by hand: they are a few lines over the libxml2 tree, and no library
 * offers OpenSim's component-path rules. */
#define _POSIX_C_SOURCE 200809L /* strtok_r */
#include "tlbf_model.h"

#include <libxml/parser.h>
#include <libxml/tree.h>
#include <libxml/xmlerror.h>

#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------ context */

/* Node marks in xmlNode._private. */
static char mark_used_node;  /* the element itself was used; look at its children */
static char mark_used_tree;  /* the element and everything below it were used */
#define USED_NODE ((void *)&mark_used_node)
#define USED_TREE ((void *)&mark_used_tree)

typedef struct note_kind {
    char *key;      /* what is aggregated: tag or "Class/property" */
    char *text;     /* the note, without the count */
    int count;
} note_kind;

typedef struct osim_ctx {
    char src[256];  /* file name used in messages */
    int strict;
    tlbf_model_desc *d;
    tlbf_error *err;
    xmlDocPtr doc;
    xmlNodePtr model;
    xmlNodePtr defaults;
    int version;
    /* element of each body (index = body index; [0] = Ground, may be NULL) */
    xmlNodePtr *body_elem;
    int cap_bodies, cap_body_elem, cap_joints, cap_coords, cap_couplings, cap_muscles,
        cap_wraps, cap_meshes;
    /* v3: joint element of each body, found while reading bodies */
    xmlNodePtr *v3_joint;
    note_kind *notes;
    int n_notes, cap_notes;
    /* the joint being read: whether each of its coordinates gave motion_type */
    int motion_given[6];
} osim_ctx;

static int fail(osim_ctx *c, xmlNodePtr at, int code, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

static int fail(osim_ctx *c, xmlNodePtr at, int code, const char *fmt, ...)
{
    char msg[TLBF_ERROR_MESSAGE_SIZE];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    long line = at ? xmlGetLineNo(at) : 0;
    if (line > 0)
        return tlbf_error_set(c->err, code, "%s:%ld: %s", c->src, line, msg);
    return tlbf_error_set(c->err, code, "%s: %s", c->src, msg);
}

static int oom(osim_ctx *c)
{
    return tlbf_error_set(c->err, TLBF_ENOMEM, "%s: out of memory", c->src);
}

/* Grow *arr (of elem-size entries, capacity *cap) to hold n + 1 entries;
 * new entries are zeroed. */
static int grow(void **arr, int *cap, int n, size_t elem)
{
    if (n < *cap)
        return 0;
    int nc = *cap ? 2 * *cap : 8;
    while (nc <= n)
        nc *= 2;
    void *p = realloc(*arr, (size_t)nc * elem);
    if (!p)
        return -1;
    memset((char *)p + (size_t)*cap * elem, 0, (size_t)(nc - *cap) * elem);
    *arr = p;
    *cap = nc;
    return 0;
}

static char *dupstr(const char *s)
{
    size_t n = strlen(s);
    char *p = malloc(n + 1);
    if (p)
        memcpy(p, s, n + 1);
    return p;
}

/* -------------------------------------------------------- XML helpers */

static int is_elem(xmlNodePtr n) { return n && n->type == XML_ELEMENT_NODE; }

static const char *tag(xmlNodePtr n) { return (const char *)n->name; }

static int tag_is(xmlNodePtr n, const char *t) { return is_elem(n) && !strcmp(tag(n), t); }

static xmlNodePtr first_elem(xmlNodePtr e)
{
    for (xmlNodePtr k = e ? e->children : NULL; k; k = k->next)
        if (is_elem(k))
            return k;
    return NULL;
}

static xmlNodePtr next_elem(xmlNodePtr k)
{
    for (k = k ? k->next : NULL; k; k = k->next)
        if (is_elem(k))
            return k;
    return NULL;
}

static xmlNodePtr child(xmlNodePtr e, const char *name)
{
    for (xmlNodePtr k = first_elem(e); k; k = next_elem(k))
        if (!strcmp(tag(k), name))
            return k;
    return NULL;
}

static void use(xmlNodePtr n)
{
    if (n && n->_private != USED_TREE)
        n->_private = USED_NODE;
}

static void use_tree(xmlNodePtr n)
{
    if (n)
        n->_private = USED_TREE;
}

/* The <objects> of a set element (OpenSim's FooSet/objects/...), the set and
 * its <objects> marked used; NULL when set is NULL or has no <objects>. */
static xmlNodePtr objects_of(xmlNodePtr set)
{
    use(set);
    xmlNodePtr objs = child(set, "objects");
    use(objs);
    return objs;
}

/* The raw value of attribute `name` when it is one text node (no allocation). */
static const char *attr(xmlNodePtr e, const char *name)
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
static char *text_of(xmlNodePtr e)
{
    size_t len = 0;
    for (xmlNodePtr k = e ? e->children : NULL; k; k = k->next)
        if ((k->type == XML_TEXT_NODE || k->type == XML_CDATA_SECTION_NODE) && k->content)
            len += strlen((const char *)k->content);
    char *s = malloc(len + 1);
    if (!s)
        return NULL;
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
    if (b != s)
        memmove(s, b, strlen(b) + 1);
    return s;
}

/* Name of an object: its name attribute, trimmed ("" when absent). */
static void name_of(xmlNodePtr e, char *buf, size_t size)
{
    const char *a = attr(e, "name");
    if (!a)
        a = "";
    while (*a && isspace((unsigned char)*a))
        ++a;
    size_t n = strlen(a);
    while (n > 0 && isspace((unsigned char)a[n - 1]))
        --n;
    if (n >= size)
        n = size - 1;
    memcpy(buf, a, n);
    buf[n] = '\0';
}

/* Property `name` of object e, or of the <defaults> object of e's class. */
static xmlNodePtr prop(osim_ctx *c, xmlNodePtr e, const char *name)
{
    xmlNodePtr p = child(e, name);
    if (!p && c->defaults && e) {
        xmlNodePtr def = child(c->defaults, tag(e));
        if (def)
            p = child(def, name);
    }
    if (p)
        use_tree(p);
    return p;
}

/* Parse up to max numbers from text; returns the count or -1 (not a number
 * or more than max). */
static int parse_numbers(const char *s, double *out, int max)
{
    int n = 0;
    const char *p = s;
    for (;;) {
        while (*p && isspace((unsigned char)*p))
            ++p;
        if (!*p)
            break;
        char *end;
        double v = strtod(p, &end);
        if (end == p || (*end && !isspace((unsigned char)*end)))
            return -1;
        if (n >= max)
            return -1;
        out[n++] = v;
        p = end;
    }
    return n;
}

static int count_tokens(const char *s)
{
    int n = 0;
    for (const char *p = s; *p;) {
        while (*p && isspace((unsigned char)*p))
            ++p;
        if (!*p)
            break;
        ++n;
        while (*p && !isspace((unsigned char)*p))
            ++p;
    }
    return n;
}

/* Exactly n finite numbers from element p. */
static int numbers_exact(osim_ctx *c, xmlNodePtr owner, xmlNodePtr p, double *v, int n)
{
    char *s = text_of(p);
    if (!s)
        return oom(c);
    double tmp[16];
    int k = parse_numbers(s, tmp, 16);
    free(s);
    if (k > n)
        k = -1;
    if (k != n) {
        char shown[64];
        char *t = text_of(p);
        snprintf(shown, sizeof shown, "%s", t ? t : "");
        free(t);
        return fail(c, p, TLBF_EPARSE, "<%s> of <%s> '%s' is '%s'; it needs %d number%s",
                    tag(p), tag(owner), attr(owner, "name") ? attr(owner, "name") : "", shown,
                    n, n == 1 ? "" : "s");
    }
    for (int i = 0; i < n; ++i) {
        if (!isfinite(tmp[i]))
            return fail(c, p, TLBF_ENUMERIC, "<%s>: %g is not a finite number", tag(p), tmp[i]);
        v[i] = tmp[i];
    }
    return 0;
}

/* Optional numeric property: leaves v untouched when absent; *found set. */
static int get_numbers(osim_ctx *c, xmlNodePtr e, const char *name, double *v, int n, int *found)
{
    xmlNodePtr p = prop(c, e, name);
    if (found)
        *found = p != NULL;
    if (!p)
        return 0;
    return numbers_exact(c, e, p, v, n);
}

static int get_required(osim_ctx *c, xmlNodePtr e, const char *name, double *v, int n)
{
    int found = 0;
    int rc = get_numbers(c, e, name, v, n, &found);
    if (rc)
        return rc;
    if (!found) {
        char nm[128];
        name_of(e, nm, sizeof nm);
        return fail(c, e, TLBF_EPARSE, "<%s> '%s' has no <%s>", tag(e), nm, name);
    }
    return 0;
}

/* A variable-length array of finite numbers (spline knots, coefficients). */
static int get_array(osim_ctx *c, xmlNodePtr p, double **out, int *n)
{
    char *s = text_of(p);
    if (!s)
        return oom(c);
    int k = count_tokens(s);
    double *v = malloc((size_t)(k > 0 ? k : 1) * sizeof *v);
    if (!v) {
        free(s);
        return oom(c);
    }
    int got = parse_numbers(s, v, k);
    free(s);
    if (got != k) {
        free(v);
        return fail(c, p, TLBF_EPARSE, "<%s>: not a list of numbers", tag(p));
    }
    for (int i = 0; i < k; ++i) {
        if (!isfinite(v[i])) {
            double bad = v[i];
            free(v);
            return fail(c, p, TLBF_ENUMERIC, "<%s>: %g is not a finite number", tag(p), bad);
        }
    }
    *out = v;
    *n = k;
    return 0;
}

/* Optional boolean property ("true"/"false", any case, or 1/0). */
static int get_bool(osim_ctx *c, xmlNodePtr e, const char *name, int *v, int *found)
{
    xmlNodePtr p = prop(c, e, name);
    if (found)
        *found = p != NULL;
    if (!p)
        return 0;
    char *s = text_of(p);
    if (!s)
        return oom(c);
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
        rc = fail(c, p, TLBF_EPARSE, "<%s>: '%s' is not true or false", name, s);
    free(s);
    return rc;
}

/* Optional string property, trimmed, into buf. */
static int get_string(osim_ctx *c, xmlNodePtr e, const char *name, char *buf, size_t size,
                      int *found)
{
    xmlNodePtr p = prop(c, e, name);
    if (found)
        *found = p != NULL;
    buf[0] = '\0';
    if (!p)
        return 0;
    char *s = text_of(p);
    if (!s)
        return oom(c);
    if (strlen(s) >= size) {
        free(s);
        return fail(c, p, TLBF_EPARSE, "<%s>: value too long", name);
    }
    memcpy(buf, s, strlen(s) + 1);
    free(s);
    return 0;
}

/* ----------------------------------------------------------------- notes */

/* Record a note of kind `key` (aggregated: one note per kind, with a count). */
static int add_note(osim_ctx *c, const char *key, xmlNodePtr at, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

static int add_note(osim_ctx *c, const char *key, xmlNodePtr at, const char *fmt, ...)
{
    for (int i = 0; i < c->n_notes; ++i) {
        if (!strcmp(c->notes[i].key, key)) {
            c->notes[i].count++;
            return 0;
        }
    }
    if (grow((void **)&c->notes, &c->cap_notes, c->n_notes, sizeof *c->notes))
        return oom(c);
    char msg[700], full[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    long line = at ? xmlGetLineNo(at) : 0;
    if (line > 0)
        snprintf(full, sizeof full, "%s:%ld: %s", c->src, line, msg);
    else
        snprintf(full, sizeof full, "%s: %s", c->src, msg);
    note_kind *k = &c->notes[c->n_notes];
    k->key = dupstr(key);
    k->text = dupstr(full);
    k->count = 1;
    if (!k->key || !k->text) {
        free(k->key);
        free(k->text);
        k->key = k->text = NULL;
        return oom(c);
    }
    c->n_notes++;
    return 0;
}

static void free_note_kinds(osim_ctx *c)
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

static int is_identity_frame(const tlbf_frame_desc *f)
{
    for (int i = 0; i < 3; ++i)
        if (f->translation[i] != 0.0 || f->rotation_xyz[i] != 0.0)
            return 0;
    return 1;
}

/* Body-fixed X-Y-Z angles of a rotation matrix (column-major). */
static void xyz_from_rotation(const double R[9], double a[3])
{
#define RR(i, j) R[(i) + 3 * (j)]
    double s = RR(0, 2);
    if (s > 1.0)
        s = 1.0;
    if (s < -1.0)
        s = -1.0;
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
static void compose(const tlbf_frame_desc *outer, const tlbf_frame_desc *inner,
                    tlbf_frame_desc *out)
{
    if (is_identity_frame(outer)) {
        *out = *inner;
        return;
    }
    if (is_identity_frame(inner)) {
        *out = *outer;
        return;
    }
    double Ro[9], Ri[9], R[9], t[3];
    tlbf_rotation_from_xyz(outer->rotation_xyz, Ro);
    tlbf_rotation_from_xyz(inner->rotation_xyz, Ri);
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            double s = 0.0;
            for (int k = 0; k < 3; ++k)
                s += Ro[i + 3 * k] * Ri[k + 3 * j];
            R[i + 3 * j] = s;
        }
        t[i] = outer->translation[i];
        for (int k = 0; k < 3; ++k)
            t[i] += Ro[i + 3 * k] * inner->translation[k];
    }
    memcpy(out->translation, t, sizeof t);
    xyz_from_rotation(R, out->rotation_xyz);
}

/* p_body = frame * p */
static void frame_apply(const tlbf_frame_desc *f, const double p[3], double out[3])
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
    if (!is_elem(e))
        return 0;
    const char *a = attr(e, "name");
    if (a) {
        snprintf(buf, size, "%s", a);
        return 1;
    }
    const char *t = tag(e);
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
    return is_elem(e) && isupper((unsigned char)tag(e)[0]) && component_name(e, b, sizeof b);
}

/* Subcomponent of e named `name`: searched below e without descending into
 * other components (property wrappers such as <objects>, <frames> are
 * transparent). */
static xmlNodePtr find_sub(xmlNodePtr e, const char *name, int depth)
{
    if (depth > 64)
        return NULL;
    for (xmlNodePtr k = first_elem(e); k; k = next_elem(k)) {
        char nm[256];
        if (is_component(k)) {
            if (component_name(k, nm, sizeof nm) && !strcmp(nm, name))
                return k;
        } else {
            xmlNodePtr r = find_sub(k, name, depth + 1);
            if (r)
                return r;
        }
    }
    return NULL;
}

static xmlNodePtr owner_of(osim_ctx *c, xmlNodePtr e)
{
    for (xmlNodePtr p = e ? e->parent : NULL; p && p != (xmlNodePtr)c->doc; p = p->parent) {
        if (p == c->model)
            return p;
        if (is_component(p))
            return p;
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
        if (n >= sizeof seg)
            return NULL;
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
        if (*p == '/')
            ++p;
    }
    return cur;
}

static int body_of_elem(osim_ctx *c, xmlNodePtr e)
{
    for (int i = 0; i < c->d->n_bodies; ++i)
        if (c->body_elem[i] == e)
            return i;
    return -1;
}

/* The body and the frame-in-body of the physical frame at element e. */
static int frame_of_elem(osim_ctx *c, xmlNodePtr e, xmlNodePtr at, int depth, int *body,
                         tlbf_frame_desc *f);

static int frame_of_path(osim_ctx *c, xmlNodePtr from, xmlNodePtr at, const char *path,
                         int depth, int *body, tlbf_frame_desc *f)
{
    if (!path[0])
        return fail(c, at, TLBF_EINVAL, "<%s>: empty frame path", tag(at));
    xmlNodePtr t = resolve_path(c, from, path);
    if (!t)
        return fail(c, at, TLBF_EINVAL, "<%s>: frame '%s' not found", tag(at), path);
    return frame_of_elem(c, t, at, depth, body, f);
}

static int frame_of_elem(osim_ctx *c, xmlNodePtr e, xmlNodePtr at, int depth, int *body,
                         tlbf_frame_desc *f)
{
    memset(f, 0, sizeof *f);
    if (depth > 32)
        return fail(c, at, TLBF_EINVAL, "frame offsets nest too deeply (a cycle of offset frames?)");
    int b = body_of_elem(c, e);
    if (b >= 0) {
        *body = b;
        return 0;
    }
    if (tag_is(e, "PhysicalOffsetFrame")) {
        use(e);
        char path[512];
        int found = 0, rc;
        if ((rc = get_string(c, e, "socket_parent", path, sizeof path, &found)))
            return rc;
        if (!found && (rc = get_string(c, e, "socket_parent_frame", path, sizeof path, &found)))
            return rc;
        if (!found)
            return fail(c, e, TLBF_EINVAL, "PhysicalOffsetFrame '%s' has no socket_parent",
                        attr(e, "name") ? attr(e, "name") : "");
        tlbf_frame_desc parent, own;
        memset(&own, 0, sizeof own);
        if ((rc = frame_of_path(c, e, e, path, depth + 1, body, &parent)))
            return rc;
        if ((rc = get_numbers(c, e, "translation", own.translation, 3, NULL)) ||
            (rc = get_numbers(c, e, "orientation", own.rotation_xyz, 3, NULL)))
            return rc;
        compose(&parent, &own, f);
        return 0;
    }
    char nm[128];
    name_of(e, nm, sizeof nm);
    return fail(c, at, TLBF_EINVAL, "<%s>: '%s' is a <%s>, not a body or offset frame", tag(at),
                nm, tag(e));
}

/* ----------------------------------------------------------- functions */

static int is_function_tag(const char *t)
{
    static const char *const names[] = {
        "Constant", "LinearFunction", "NaturalCubicSpline", "natCubicSpline", "SimmSpline",
        "PiecewiseLinearFunction", "PolynomialFunction", "MultiplierFunction", "GCVSpline",
        "StepFunction", "Sine", "PiecewiseConstantFunction", "FunctionAdapter",
        "MultivariatePolynomialFunction", "ExpressionBasedFunction", "LinearFunctionOld"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; ++i)
        if (!strcmp(t, names[i]))
            return 1;
    return 0;
}

/* The function element of property `pname` of e: either a wrapper
 * <pname><Class>...</Class></pname> (OpenSim <= 3) or <Class name="pname">
 * (OpenSim 4); also looked up in <defaults>. */
static xmlNodePtr function_elem(osim_ctx *c, xmlNodePtr e, const char *pname, int *err_rc)
{
    *err_rc = 0;
    for (int pass = 0; pass < 2; ++pass) {
        xmlNodePtr holder = e;
        if (pass == 1) {
            holder = c->defaults && e ? child(c->defaults, tag(e)) : NULL;
            if (!holder)
                break;
        }
        xmlNodePtr w = child(holder, pname);
        if (w) {
            use(w);
            xmlNodePtr f = first_elem(w);
            if (!f) {
                *err_rc = fail(c, w, TLBF_EINVAL, "<%s> holds no function", pname);
                return NULL;
            }
            if (next_elem(f)) {
                *err_rc = fail(c, w, TLBF_EINVAL, "<%s> holds more than one function", pname);
                return NULL;
            }
            return f;
        }
        for (xmlNodePtr k = first_elem(holder); k; k = next_elem(k)) {
            const char *nm = attr(k, "name");
            if (nm && !strcmp(nm, pname) && is_function_tag(tag(k)))
                return k;
        }
    }
    return NULL;
}

static int knots(osim_ctx *c, xmlNodePtr fe, tlbf_function *f)
{
    xmlNodePtr xe = prop(c, fe, "x"), ye = prop(c, fe, "y");
    if (!xe || !ye)
        return fail(c, fe, TLBF_EINVAL, "<%s> needs <x> and <y>", tag(fe));
    int nx = 0, ny = 0, rc;
    if ((rc = get_array(c, xe, &f->x, &nx)))
        return rc;
    if ((rc = get_array(c, ye, &f->y, &ny)))
        return rc;
    if (nx != ny)
        return fail(c, fe, TLBF_EINVAL, "<%s>: %d x values but %d y values", tag(fe), nx, ny);
    if (nx < 1)
        return fail(c, fe, TLBF_EINVAL, "<%s>: no knots", tag(fe));
    f->n = nx;
    return 0;
}

/* Read the function at element fe, taking n_args arguments, into f (which
 * must be zeroed). On failure f may hold arrays: the caller frees it. */
static int parse_function(osim_ctx *c, xmlNodePtr fe, int n_args, tlbf_function *f, int depth)
{
    int rc;
    const char *t = tag(fe);
    use(fe);
    if (depth > 16)
        return fail(c, fe, TLBF_EINVAL, "functions nest too deeply");
    memset(f, 0, sizeof *f);
    f->scale = 1.0;
    f->n_args = n_args;
    if (!strcmp(t, "Constant")) {
        double v = 0.0;
        if ((rc = get_numbers(c, fe, "value", &v, 1, NULL)))
            return rc;
        f->type = TLBF_FN_CONSTANT;
        f->n = 1;
        if (!(f->c = malloc(sizeof *f->c)))
            return oom(c);
        f->c[0] = v;
    } else if (!strcmp(t, "LinearFunction")) {
        xmlNodePtr ce = prop(c, fe, "coefficients");
        f->type = TLBF_FN_LINEAR;
        if (!ce) {
            /* OpenSim's default LinearFunction: slope 1, intercept 0 */
            if (n_args != 1)
                return fail(c, fe, TLBF_EINVAL,
                            "LinearFunction without coefficients needs one argument, has %d",
                            n_args);
            if (!(f->c = malloc(2 * sizeof *f->c)))
                return oom(c);
            f->c[0] = 1.0;
            f->c[1] = 0.0;
            f->n = 2;
        } else {
            int n = 0;
            if ((rc = get_array(c, ce, &f->c, &n)))
                return rc;
            f->n = n;
            if (n != n_args + 1)
                return fail(c, ce, TLBF_EINVAL,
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
        f->type = !strcmp(t, "PiecewiseLinearFunction") ? TLBF_FN_PIECEWISE_LINEAR
                                                        : TLBF_FN_SIMM_SPLINE;
        if (n_args != 1)
            return fail(c, fe, TLBF_EINVAL, "<%s> is a function of one coordinate, used with %d",
                        t, n_args);
        if ((rc = knots(c, fe, f)))
            return rc;
    } else if (!strcmp(t, "PolynomialFunction")) {
        xmlNodePtr ce = prop(c, fe, "coefficients");
        if (!ce)
            return fail(c, fe, TLBF_EINVAL, "PolynomialFunction has no <coefficients>");
        if (n_args != 1)
            return fail(c, fe, TLBF_EINVAL,
                        "PolynomialFunction is a function of one coordinate, used with %d",
                        n_args);
        int n = 0;
        if ((rc = get_array(c, ce, &f->c, &n)))
            return rc;
        if (n < 1)
            return fail(c, ce, TLBF_EINVAL, "PolynomialFunction has no coefficients");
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
        if ((rc = get_numbers(c, fe, "scale", &s, 1, NULL)))
            return rc;
        xmlNodePtr inner = function_elem(c, fe, "function", &rc);
        if (rc)
            return rc;
        if (!inner)
            return fail(c, fe, TLBF_EINVAL, "MultiplierFunction has no inner <function>");
        if ((rc = parse_function(c, inner, n_args, f, depth + 1)))
            return rc;
        f->scale *= s;
        return 0; /* inner already prepared */
    } else {
        return fail(c, fe, TLBF_EUNSUPPORTED,
                    "function type <%s> is not supported (supported: Constant, LinearFunction, "
                    "NaturalCubicSpline, SimmSpline, PiecewiseLinearFunction, "
                    "PolynomialFunction, MultiplierFunction)",
                    t);
    }
    tlbf_error e2;
    tlbf_error_clear(&e2);
    if (tlbf_function_prepare(f, &e2) != TLBF_OK)
        return fail(c, fe, e2.code ? e2.code : TLBF_EINVAL, "<%s>: %s", t, e2.message);
    return 0;
}

/* Function property `pname` of e into f; *found = 0 when absent. */
static int get_function(osim_ctx *c, xmlNodePtr e, const char *pname, int n_args,
                        tlbf_function *f, int *found)
{
    int rc = 0;
    xmlNodePtr fe = function_elem(c, e, pname, &rc);
    *found = fe != NULL;
    if (rc || !fe)
        return rc;
    rc = parse_function(c, fe, n_args, f, 0);
    if (rc)
        tlbf_function_free(f);
    return rc;
}

/* Add a constant to a function's value (exact for every supported type,
 * all being linear in their y data). */
static int function_shift(tlbf_function *f, double t)
{
    if (t == 0.0)
        return 0;
    if (f->scale == 0.0)
        return -1;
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

/* ------------------------------------------------------ geometry, wraps */

static int add_mesh(osim_ctx *c, xmlNodePtr at, const char *file, const double scale[3], int body,
                    const tlbf_frame_desc *offset)
{
    tlbf_model_desc *d = c->d;
    if (grow((void **)&d->meshes, &c->cap_meshes, d->n_meshes, sizeof *d->meshes))
        return oom(c);
    tlbf_mesh_desc *m = &d->meshes[d->n_meshes];
    memset(m, 0, sizeof *m);
    if (!(m->file = dupstr(file)))
        return oom(c);
    memcpy(m->scale, scale, 3 * sizeof(double));
    m->frame_body = body;
    m->offset = *offset;
    d->n_meshes++;
    (void)at;
    return 0;
}

/* OpenSim 4: <attached_geometry> of a frame. */
static int read_attached_geometry(osim_ctx *c, xmlNodePtr frame_elem, int body)
{
    xmlNodePtr ag = child(frame_elem, "attached_geometry");
    if (!ag)
        return 0;
    use(ag);
    for (xmlNodePtr g = first_elem(ag); g; g = next_elem(g)) {
        if (!tag_is(g, "Mesh"))
            continue; /* other display geometry: reported by the final walk */
        use(g);
        char file[1024], sock[512];
        int found = 0, rc;
        double scale[3] = {1, 1, 1};
        if ((rc = get_string(c, g, "mesh_file", file, sizeof file, &found)))
            return rc;
        if (!found || !file[0])
            return fail(c, g, TLBF_EINVAL, "Mesh has no <mesh_file>");
        if ((rc = get_numbers(c, g, "scale_factors", scale, 3, NULL)))
            return rc;
        tlbf_frame_desc off;
        memset(&off, 0, sizeof off);
        int b = body;
        if ((rc = get_string(c, g, "socket_frame", sock, sizeof sock, &found)))
            return rc;
        if (found && sock[0] && strcmp(sock, "..")) {
            if ((rc = frame_of_path(c, g, g, sock, 0, &b, &off)))
                return rc;
        }
        if ((rc = add_mesh(c, g, file, scale, b, &off)))
            return rc;
    }
    return 0;
}

/* OpenSim <= 3: <VisibleObject> with geometry_files or a GeometrySet. */
static int read_visible_object(osim_ctx *c, xmlNodePtr body_elem, int body)
{
    xmlNodePtr vo = child(body_elem, "VisibleObject");
    if (!vo)
        return 0;
    use(vo);
    int rc;
    double vs[3] = {1, 1, 1}, vt[6] = {0, 0, 0, 0, 0, 0};
    if ((rc = get_numbers(c, vo, "scale_factors", vs, 3, NULL)) ||
        (rc = get_numbers(c, vo, "transform", vt, 6, NULL)))
        return rc;
    tlbf_frame_desc vf;
    memcpy(vf.rotation_xyz, vt, 3 * sizeof(double));
    memcpy(vf.translation, vt + 3, 3 * sizeof(double));
    xmlNodePtr gf = prop(c, vo, "geometry_files");
    if (gf) {
        char *s = text_of(gf);
        if (!s)
            return oom(c);
        char *save = NULL;
        for (char *tok = strtok_r(s, " \t\r\n", &save); tok; tok = strtok_r(NULL, " \t\r\n", &save)) {
            if ((rc = add_mesh(c, gf, tok, vs, body, &vf))) {
                free(s);
                return rc;
            }
        }
        free(s);
    }
    xmlNodePtr gs = child(vo, "GeometrySet");
    if (gs) {
        for (xmlNodePtr g = first_elem(objects_of(gs)); g; g = next_elem(g)) {
            if (!tag_is(g, "DisplayGeometry"))
                continue;
            use(g);
            char file[1024];
            int found = 0;
            double gsf[3] = {1, 1, 1}, gt[6] = {0, 0, 0, 0, 0, 0};
            if ((rc = get_string(c, g, "geometry_file", file, sizeof file, &found)) ||
                (rc = get_numbers(c, g, "scale_factors", gsf, 3, NULL)) ||
                (rc = get_numbers(c, g, "transform", gt, 6, NULL)))
                return rc;
            if (!file[0])
                continue;
            tlbf_frame_desc gfd, off;
            memcpy(gfd.rotation_xyz, gt, 3 * sizeof(double));
            memcpy(gfd.translation, gt + 3, 3 * sizeof(double));
            compose(&vf, &gfd, &off);
            double sc[3] = {vs[0] * gsf[0], vs[1] * gsf[1], vs[2] * gsf[2]};
            if ((rc = add_mesh(c, g, file, sc, body, &off)))
                return rc;
        }
    }
    return 0;
}

static int read_wrap_objects(osim_ctx *c, xmlNodePtr frame_elem, int body)
{
    xmlNodePtr objs = objects_of(child(frame_elem, "WrapObjectSet"));
    tlbf_model_desc *d = c->d;
    for (xmlNodePtr w = first_elem(objs); w; w = next_elem(w)) {
        const char *t = tag(w);
        tlbf_wrap_type type;
        if (!strcmp(t, "WrapSphere"))
            type = TLBF_WRAP_SPHERE;
        else if (!strcmp(t, "WrapCylinder"))
            type = TLBF_WRAP_CYLINDER;
        else if (!strcmp(t, "WrapEllipsoid"))
            type = TLBF_WRAP_ELLIPSOID;
        else if (!strcmp(t, "WrapTorus"))
            type = TLBF_WRAP_TORUS;
        else
            return fail(c, w, TLBF_EUNSUPPORTED,
                        "wrap object type <%s> is not supported (WrapSphere, WrapCylinder, "
                        "WrapEllipsoid, WrapTorus are)",
                        t);
        use(w);
        char nm[256];
        name_of(w, nm, sizeof nm);
        if (!nm[0])
            return fail(c, w, TLBF_EINVAL, "<%s> has no name", t);
        if (tlbf_model_find_wrap_object(d, nm) >= 0)
            return fail(c, w, TLBF_EINVAL, "wrap object name '%s' is used twice", nm);
        if (grow((void **)&d->wrap_objects, &c->cap_wraps, d->n_wrap_objects,
                 sizeof *d->wrap_objects))
            return oom(c);
        tlbf_wrap_object_desc *o = &d->wrap_objects[d->n_wrap_objects];
        memset(o, 0, sizeof *o);
        if (!(o->name = dupstr(nm)))
            return oom(c);
        d->n_wrap_objects++;
        o->type = type;
        o->body = body;
        o->loc.line = (int)xmlGetLineNo(w);
        o->active = 1;
        int rc;
        if ((rc = get_numbers(c, w, "xyz_body_rotation", o->frame.rotation_xyz, 3, NULL)) ||
            (rc = get_numbers(c, w, "translation", o->frame.translation, 3, NULL)) ||
            (rc = get_bool(c, w, "active", &o->active, NULL)))
            return rc;
        char q[16];
        int found = 0;
        if ((rc = get_string(c, w, "quadrant", q, sizeof q, &found)))
            return rc;
        if (!found || !q[0])
            snprintf(q, sizeof q, "all");
        for (char *p = q; *p; ++p)
            *p = (char)tolower((unsigned char)*p);
        const char *qq = q[0] == '+' ? q + 1 : q;
        if (strcmp(qq, "all") && strcmp(qq, "x") && strcmp(qq, "y") && strcmp(qq, "z") &&
            strcmp(qq, "-x") && strcmp(qq, "-y") && strcmp(qq, "-z"))
            return fail(c, w, TLBF_EINVAL,
                        "%s '%s': quadrant '%s' is not one of all, x, -x, y, -y, z, -z", t, nm, q);
        memcpy(o->quadrant, qq, strlen(qq) + 1); /* at most "all" / "-x": fits */
        switch (type) {
        case TLBF_WRAP_SPHERE: rc = get_required(c, w, "radius", &o->radius, 1); break;
        case TLBF_WRAP_CYLINDER:
            if (!(rc = get_required(c, w, "radius", &o->radius, 1)))
                rc = get_required(c, w, "length", &o->length, 1);
            break;
        case TLBF_WRAP_ELLIPSOID: rc = get_required(c, w, "dimensions", o->radii, 3); break;
        case TLBF_WRAP_TORUS:
            if (!(rc = get_required(c, w, "inner_radius", &o->inner_radius, 1)))
                rc = get_required(c, w, "outer_radius", &o->outer_radius, 1);
            break;
        }
        if (rc)
            return rc;
        use_tree(child(w, "VisibleObject"));      /* display only */
        use_tree(child(w, "display_preference")); /* display only */
    }
    return 0;
}

/* -------------------------------------------------------------- bodies */

/* Some published models (MoBL 2016's clavicle and scapula) give products of
 * inertia in the opposite sign convention (+integral of xy dm, as SIMM
 * wrote them): as printed the tensor is not physical, negated it is.
 * OpenSim builds them unchecked. tlbf flips the sign and says so in a note
 * naming the body and line (--strict makes that an error); a tensor that
 * no sign makes physical is left for validation to refuse. */
static int repair_inertia_sign(osim_ctx *c, xmlNodePtr at, const char *name, double I[6])
{
    double lam[3], flipped[6] = {I[0], I[1], I[2], -I[3], -I[4], -I[5]}, lam_f[3];
    if (tlbf_inertia_check(I, lam) <= 0 || tlbf_inertia_check(flipped, lam_f) != 0)
        return 0;
    memcpy(I, flipped, sizeof flipped);
    char key[300];
    snprintf(key, sizeof key, "inertia-sign/%s", name);
    return add_note(c, key, at,
                    "body '%s': inertia as written is not physical (principal moments %g %g %g "
                    "violate the triangle inequality); its products of inertia were negated "
                    "(the opposite sign convention), which makes it physical (principal "
                    "moments %g %g %g)", name, lam[0], lam[1], lam[2], lam_f[0], lam_f[1], lam_f[2]);
}

static int add_body(osim_ctx *c, xmlNodePtr e, const char *name, int v4)
{
    tlbf_model_desc *d = c->d;
    if (tlbf_model_find_body(d, name) >= 0)
        return fail(c, e, TLBF_EINVAL, "body name '%s' is used twice", name);
    if (grow((void **)&d->bodies, &c->cap_bodies, d->n_bodies, sizeof *d->bodies))
        return oom(c);
    int old_cap = c->cap_body_elem;
    if (grow((void **)&c->body_elem, &c->cap_body_elem, d->n_bodies, sizeof *c->body_elem))
        return oom(c);
    if (c->cap_body_elem != old_cap) { /* keep v3_joint the same size as body_elem */
        xmlNodePtr *vj = realloc(c->v3_joint, (size_t)c->cap_body_elem * sizeof *vj);
        if (!vj)
            return oom(c);
        memset(vj + old_cap, 0, (size_t)(c->cap_body_elem - old_cap) * sizeof *vj);
        c->v3_joint = vj;
    }
    tlbf_body_desc *b = &d->bodies[d->n_bodies];
    memset(b, 0, sizeof *b);
    if (!(b->name = dupstr(name)))
        return oom(c);
    c->body_elem[d->n_bodies] = e;
    c->v3_joint[d->n_bodies] = NULL;
    int idx = d->n_bodies++;
    b->loc.line = (int)xmlGetLineNo(e);
    int rc;
    if ((rc = get_numbers(c, e, "mass", &b->mass, 1, NULL)) ||
        (rc = get_numbers(c, e, "mass_center", b->mass_center, 3, NULL)))
        return rc;
    xmlNodePtr in = prop(c, e, "inertia");
    if (in) {
        char *s = text_of(in);
        if (!s)
            return oom(c);
        double v[6];
        int n = parse_numbers(s, v, 6);
        free(s);
        if (n == 3) {
            v[3] = v[4] = v[5] = 0.0;
        } else if (n != 6) {
            return fail(c, in, TLBF_EPARSE,
                        "body '%s': <inertia> needs 6 numbers (Ixx Iyy Izz Ixy Ixz Iyz)", name);
        }
        for (int i = 0; i < 6; ++i)
            if (!isfinite(v[i]))
                return fail(c, in, TLBF_ENUMERIC, "body '%s': inertia is not finite", name);
        memcpy(b->inertia, v, sizeof v);
    } else {
        static const char *const keys[6] = {"inertia_xx", "inertia_yy", "inertia_zz",
                                            "inertia_xy", "inertia_xz", "inertia_yz"};
        for (int i = 0; i < 6; ++i)
            if ((rc = get_numbers(c, e, keys[i], &b->inertia[i], 1, NULL)))
                return rc;
    }
    if (!isfinite(b->mass))
        return fail(c, e, TLBF_ENUMERIC, "body '%s': mass is not finite", name);
    if ((rc = repair_inertia_sign(c, in ? in : e, name, b->inertia)))
        return rc;
    if ((rc = read_wrap_objects(c, e, idx)))
        return rc;
    if (v4) {
        if ((rc = read_attached_geometry(c, e, idx)))
            return rc;
    } else {
        if ((rc = read_visible_object(c, e, idx)))
            return rc;
        xmlNodePtr j = child(e, "Joint");
        if (j) {
            use(j);
            c->v3_joint[idx] = first_elem(j);
            if (next_elem(c->v3_joint[idx]))
                return fail(c, next_elem(c->v3_joint[idx]), TLBF_EINVAL,
                            "body '%s' holds more than one joint", name);
        }
    }
    use_tree(child(e, "FrameGeometry"));
    return 0;
}

static int read_ground(osim_ctx *c, xmlNodePtr g, int v4)
{
    /* body 0 exists already (tlbf_model_desc_init); ground's mass
     * properties in OpenSim 3 files (often 1 1 1) are meaningless: skipped */
    c->body_elem[0] = g;
    use(g);
    if (!g)
        return 0;
    static const char *const skip[] = {"mass", "mass_center", "inertia", "inertia_xx",
                                       "inertia_yy", "inertia_zz", "inertia_xy",
                                       "inertia_xz", "inertia_yz", "FrameGeometry"};
    for (size_t i = 0; i < sizeof skip / sizeof skip[0]; ++i)
        use_tree(child(g, skip[i]));
    xmlNodePtr j = child(g, "Joint");
    if (j) {
        if (first_elem(j))
            return fail(c, j, TLBF_EINVAL, "the ground body has a joint");
        use(j);
    }
    int rc;
    if ((rc = read_wrap_objects(c, g, 0)))
        return rc;
    return v4 ? read_attached_geometry(c, g, 0) : read_visible_object(c, g, 0);
}

/* -------------------------------------------------------------- joints */

static int add_coordinate(osim_ctx *c, xmlNodePtr ce, int joint, int *index, int *motion_given)
{
    tlbf_model_desc *d = c->d;
    char nm[256];
    name_of(ce, nm, sizeof nm);
    if (!nm[0])
        return fail(c, ce, TLBF_EINVAL, "Coordinate has no name");
    if (tlbf_model_find_coordinate(d, nm) >= 0)
        return fail(c, ce, TLBF_EINVAL, "coordinate name '%s' is used twice", nm);
    if (grow((void **)&d->coords, &c->cap_coords, d->n_coords, sizeof *d->coords))
        return oom(c);
    tlbf_coordinate_desc *q = &d->coords[d->n_coords];
    memset(q, 0, sizeof *q);
    if (!(q->name = dupstr(nm)))
        return oom(c);
    *index = d->n_coords++;
    use(ce);
    q->joint = joint;
    q->loc.line = (int)xmlGetLineNo(ce);
    q->range[0] = -10.0; /* OpenSim's defaults */
    q->range[1] = 10.0;
    q->motion = TLBF_MOTION_ROTATIONAL; /* decided by the joint unless given */
    *motion_given = 0;
    int rc, prescribed = 0, found = 0;
    if ((rc = get_numbers(c, ce, "default_value", &q->default_value, 1, NULL)) ||
        (rc = get_numbers(c, ce, "default_speed_value", &q->default_speed, 1, NULL)) ||
        (rc = get_numbers(c, ce, "range", q->range, 2, NULL)) ||
        (rc = get_bool(c, ce, "locked", &q->locked, NULL)) ||
        (rc = get_bool(c, ce, "clamped", &q->clamped, NULL)) ||
        (rc = get_bool(c, ce, "prescribed", &prescribed, NULL)))
        return rc;
    if (!(q->range[0] <= q->range[1]))
        return fail(c, child(ce, "range"), TLBF_EINVAL,
                    "coordinate '%s': range %g %g has its minimum above its maximum", nm,
                    q->range[0], q->range[1]);
    if (prescribed)
        return fail(c, ce, TLBF_EUNSUPPORTED,
                    "coordinate '%s' is prescribed: prescribed motion is not supported", nm);
    xmlNodePtr pf = child(ce, "prescribed_function");
    if (pf) {
        use_tree(pf);
        if (first_elem(pf) && !prescribed)
            add_note(c, "Coordinate/prescribed_function", pf,
                     "<prescribed_function> of coordinate '%s' ignored (prescribed is false)", nm);
    }
    char mt[64];
    if ((rc = get_string(c, ce, "motion_type", mt, sizeof mt, &found)))
        return rc;
    if (found) {
        for (char *p = mt; *p; ++p)
            *p = (char)tolower((unsigned char)*p);
        if (!strcmp(mt, "rotational"))
            q->motion = TLBF_MOTION_ROTATIONAL;
        else if (!strcmp(mt, "translational"))
            q->motion = TLBF_MOTION_TRANSLATIONAL;
        else if (!strcmp(mt, "coupled"))
            q->motion = TLBF_MOTION_COUPLED;
        else
            return fail(c, ce, TLBF_EINVAL, "coordinate '%s': unknown motion_type '%s'", nm, mt);
        *motion_given = 1;
    }
    /* assembly hints and GUI keys: no effect on the model's dynamics */
    use_tree(child(ce, "initial_value"));
    use_tree(child(ce, "keys"));
    use_tree(child(ce, "is_free_to_satisfy_constraints"));
    return 0;
}

static int split_names(osim_ctx *c, xmlNodePtr e, char names[6][256], int *n)
{
    char *s = text_of(e);
    if (!s)
        return oom(c);
    *n = 0;
    char *save = NULL;
    for (char *tok = strtok_r(s, " \t\r\n", &save); tok; tok = strtok_r(NULL, " \t\r\n", &save)) {
        if (*n >= 6) {
            free(s);
            return fail(c, e, TLBF_EINVAL, "<%s>: more than 6 coordinates", tag(e));
        }
        snprintf(names[*n], 256, "%s", tok);
        (*n)++;
    }
    free(s);
    return 0;
}

static const char *const axis_names[6] = {"rotation1",    "rotation2",    "rotation3",
                                          "translation1", "translation2", "translation3"};

static int read_spatial_transform(osim_ctx *c, xmlNodePtr je, tlbf_joint_desc *j, int first_coord)
{
    char jn[256];
    snprintf(jn, sizeof jn, "%s", j->name);
    xmlNodePtr st = child(je, "SpatialTransform");
    if (!st) {
        if (child(je, "TransformAxisSet"))
            return fail(c, child(je, "TransformAxisSet"), TLBF_EUNSUPPORTED,
                        "CustomJoint '%s': <TransformAxisSet> (OpenSim before 1.9.1) is not "
                        "supported; open and save the model in OpenSim to update it",
                        jn);
        return fail(c, je, TLBF_EINVAL, "CustomJoint '%s' has no <SpatialTransform>", jn);
    }
    use(st);
    xmlNodePtr axes_e[6] = {0};
    for (xmlNodePtr a = first_elem(st); a; a = next_elem(a)) {
        if (!tag_is(a, "TransformAxis"))
            continue; /* reported by the final walk */
        char an[64];
        name_of(a, an, sizeof an);
        int k = -1;
        for (int i = 0; i < 6; ++i)
            if (!strcmp(an, axis_names[i]))
                k = i;
        if (k < 0)
            return fail(c, a, TLBF_EINVAL,
                        "CustomJoint '%s': TransformAxis '%s' is not one of rotation1..3, "
                        "translation1..3",
                        jn, an);
        if (axes_e[k])
            return fail(c, a, TLBF_EINVAL, "CustomJoint '%s': TransformAxis '%s' given twice", jn,
                        an);
        axes_e[k] = a;
    }
    static const double default_axes[6][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1},
                                              {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    int used[6] = {0};
    for (int k = 0; k < 6; ++k) {
        tlbf_axis_desc *ax = &j->axes[k];
        memcpy(ax->axis, default_axes[k], sizeof ax->axis);
        xmlNodePtr a = axes_e[k];
        int rc;
        if (!a) {
            if ((rc = tlbf_function_make_constant(&ax->function, 0.0, c->err)))
                return rc;
            continue;
        }
        use(a);
        if ((rc = get_numbers(c, a, "axis", ax->axis, 3, NULL)))
            return rc;
        double nrm = sqrt(ax->axis[0] * ax->axis[0] + ax->axis[1] * ax->axis[1] +
                          ax->axis[2] * ax->axis[2]);
        if (!(nrm > 0.0))
            return fail(c, a, TLBF_EINVAL, "CustomJoint '%s': %s has a zero axis", jn,
                        axis_names[k]);
        char names[6][256];
        int n = 0;
        xmlNodePtr ce = prop(c, a, "coordinates");
        if (!ce)
            ce = prop(c, a, "coordinate");
        if (ce && (rc = split_names(c, ce, names, &n)))
            return rc;
        for (int i = 0; i < n; ++i) {
            int q = tlbf_model_find_coordinate(c->d, names[i]);
            int m = -1;
            for (int t = 0; t < j->n_coords; ++t)
                if (j->coords[t] == q)
                    m = t;
            if (q < first_coord || m < 0)
                return fail(c, ce, TLBF_EINVAL,
                            "CustomJoint '%s': %s uses coordinate '%s', which is not one of "
                            "the joint's coordinates",
                            jn, axis_names[k], names[i]);
            ax->coords[i] = q;
            used[m] = 1;
        }
        ax->n_coords = n;
        int found = 0;
        if ((rc = get_function(c, a, "function", n, &ax->function, &found)))
            return rc;
        if (!found) {
            /* OpenSim (SpatialTransform::connectToJoint): identity for one
             * coordinate, the constant 0 for none */
            if (n == 0)
                rc = tlbf_function_make_constant(&ax->function, 0.0, c->err);
            else if (n == 1) {
                const double one = 1.0;
                rc = tlbf_function_make_linear(&ax->function, 1, &one, 0.0, c->err);
            } else
                rc = fail(c, a, TLBF_EINVAL,
                          "CustomJoint '%s': %s has %d coordinates but no function", jn,
                          axis_names[k], n);
            if (rc)
                return rc;
        }
    }
    for (int t = 0; t < j->n_coords; ++t)
        if (!used[t])
            return fail(c, je, TLBF_EINVAL,
                        "CustomJoint '%s': coordinate '%s' drives none of the TransformAxes", jn,
                        c->d->coords[j->coords[t]].name);
    /* Motion types where the file gives none (OpenSim <= 3 files, most 4.x
     * files): a coordinate that drives exactly one axis, as that axis'
     * displacement (linear, slope 1, intercept 0), is rotational or
     * translational by the axis; any other use is coupled. (OpenSim's own
     * CustomJoint::constructCoordinates looks at the rotation axes only and
     * tests the coordinate's index instead of the axis'; this is the rule it
     * means.) */
    for (int t = 0; t < j->n_coords; ++t) {
        tlbf_coordinate_desc *q = &c->d->coords[j->coords[t]];
        if (c->motion_given[t])
            continue;
        int uses = 0, identity_axis = -1;
        for (int k = 0; k < 6; ++k) {
            const tlbf_axis_desc *ax = &j->axes[k];
            for (int i = 0; i < ax->n_coords; ++i) {
                if (ax->coords[i] != j->coords[t])
                    continue;
                ++uses;
                if (ax->n_coords == 1 && ax->function.type == TLBF_FN_LINEAR &&
                    ax->function.n == 2 && ax->function.c[0] == 1.0 &&
                    ax->function.c[1] == 0.0 && ax->function.scale == 1.0)
                    identity_axis = k;
            }
        }
        if (uses == 1 && identity_axis >= 0)
            q->motion = identity_axis < 3 ? TLBF_MOTION_ROTATIONAL : TLBF_MOTION_TRANSLATIONAL;
        else
            q->motion = TLBF_MOTION_COUPLED;
    }
    return 0;
}

typedef struct joint_type_info {
    const char *tag;
    tlbf_joint_type type;
    int n_coords;
} joint_type_info;

/* SliderJoint and PlanarJoint have no type of their own in tlbf: they are
 * written as the custom joints they are (translation along the joint
 * frame's x; rotation about z then translations along x and y, all in the
 * parent's joint frame, as Simbody's Slider and Planar mobilizers). */
static const joint_type_info joint_types[] = {
    {"WeldJoint", TLBF_JOINT_WELD, 0},         {"PinJoint", TLBF_JOINT_PIN, 1},
    {"UniversalJoint", TLBF_JOINT_UNIVERSAL, 2}, {"GimbalJoint", TLBF_JOINT_GIMBAL, 3},
    {"BallJoint", TLBF_JOINT_BALL, 3},         {"FreeJoint", TLBF_JOINT_FREE, 6},
    {"CustomJoint", TLBF_JOINT_CUSTOM, -1},    {"SliderJoint", TLBF_JOINT_CUSTOM, 1},
    {"PlanarJoint", TLBF_JOINT_CUSTOM, 3},
};

/* The custom-joint axes of a SliderJoint (1 coordinate) or PlanarJoint (3). */
static int synthesize_axes(osim_ctx *c, tlbf_joint_desc *j)
{
    /* axis slots: rotation about z, x, y (independent directions), then
     * translations along x, y, z */
    static const double dirs[6][3] = {{0, 0, 1}, {1, 0, 0}, {0, 1, 0},
                                      {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    /* which coordinate drives each slot (-1: constant 0) */
    const int planar[6] = {0, -1, -1, 1, 2, -1}, slider[6] = {-1, -1, -1, 0, -1, -1};
    const int *use_q = j->n_coords == 3 ? planar : slider;
    for (int k = 0; k < 6; ++k) {
        tlbf_axis_desc *ax = &j->axes[k];
        memcpy(ax->axis, dirs[k], sizeof ax->axis);
        int rc;
        if (use_q[k] < 0) {
            rc = tlbf_function_make_constant(&ax->function, 0.0, c->err);
        } else {
            const double one = 1.0;
            ax->n_coords = 1;
            ax->coords[0] = j->coords[use_q[k]];
            rc = tlbf_function_make_linear(&ax->function, 1, &one, 0.0, c->err);
        }
        if (rc)
            return rc;
    }
    for (int t = 0; t < j->n_coords; ++t) {
        if (!c->motion_given[t])
            c->d->coords[j->coords[t]].motion =
                (j->n_coords == 3 && t == 0) ? TLBF_MOTION_ROTATIONAL : TLBF_MOTION_TRANSLATIONAL;
    }
    return 0;
}

/* One joint: je is the joint element; for OpenSim <= 3 child_body is the body
 * that holds it, for OpenSim 4 -1. */
static int read_joint(osim_ctx *c, xmlNodePtr je, int child_body)
{
    tlbf_model_desc *d = c->d;
    const joint_type_info *ti = NULL;
    for (size_t i = 0; i < sizeof joint_types / sizeof joint_types[0]; ++i)
        if (!strcmp(tag(je), joint_types[i].tag))
            ti = &joint_types[i];
    char jn[256];
    name_of(je, jn, sizeof jn);
    if (!ti)
        return fail(c, je, TLBF_EUNSUPPORTED,
                    "joint '%s': joint type <%s> is not supported (WeldJoint, PinJoint, "
                    "SliderJoint, PlanarJoint, UniversalJoint, GimbalJoint, BallJoint, "
                    "FreeJoint, CustomJoint are)",
                    jn, tag(je));
    use(je);
    if (!jn[0])
        return fail(c, je, TLBF_EINVAL, "<%s> has no name", tag(je));
    for (int i = 0; i < d->n_joints; ++i)
        if (!strcmp(d->joints[i].name, jn))
            return fail(c, je, TLBF_EINVAL, "joint name '%s' is used twice", jn);
    int rev = 0, rc;
    if ((rc = get_bool(c, je, "reverse", &rev, NULL)))
        return rc;
    if (rev)
        return fail(c, je, TLBF_EUNSUPPORTED, "joint '%s': reversed joints are not supported", jn);
    if (grow((void **)&d->joints, &c->cap_joints, d->n_joints,
             sizeof *d->joints))
        return oom(c);
    tlbf_joint_desc *j = &d->joints[d->n_joints];
    memset(j, 0, sizeof *j);
    if (!(j->name = dupstr(jn)))
        return oom(c);
    int ji = d->n_joints++;
    j->type = ti->type;
    j->loc.line = (int)xmlGetLineNo(je);

    if (child_body < 0) { /* OpenSim 4: sockets */
        char pp[512], cp[512];
        int fp = 0, fc = 0;
        if ((rc = get_string(c, je, "socket_parent_frame", pp, sizeof pp, &fp)) ||
            (rc = get_string(c, je, "socket_child_frame", cp, sizeof cp, &fc)))
            return rc;
        if (!fp || !fc)
            return fail(c, je, TLBF_EINVAL,
                        "joint '%s' needs socket_parent_frame and socket_child_frame", jn);
        use(child(je, "frames"));
        if ((rc = frame_of_path(c, je, child(je, "socket_parent_frame"), pp, 0, &j->parent,
                                &j->in_parent)) ||
            (rc = frame_of_path(c, je, child(je, "socket_child_frame"), cp, 0, &j->child,
                                &j->in_child)))
            return rc;
    } else { /* OpenSim <= 3: inside the child body */
        char pb[256];
        int found = 0;
        if ((rc = get_string(c, je, "parent_body", pb, sizeof pb, &found)))
            return rc;
        if (!found || !pb[0])
            return fail(c, je, TLBF_EINVAL, "joint '%s' has no <parent_body>", jn);
        j->parent = tlbf_model_find_body(d, pb);
        if (j->parent < 0)
            return fail(c, child(je, "parent_body"), TLBF_EINVAL,
                        "joint '%s': parent body '%s' not found", jn, pb);
        j->child = child_body;
        if ((rc = get_numbers(c, je, "location_in_parent", j->in_parent.translation, 3, NULL)) ||
            (rc = get_numbers(c, je, "orientation_in_parent", j->in_parent.rotation_xyz, 3,
                              NULL)) ||
            (rc = get_numbers(c, je, "location", j->in_child.translation, 3, NULL)) ||
            (rc = get_numbers(c, je, "orientation", j->in_child.rotation_xyz, 3, NULL)))
            return rc;
    }
    if (j->child == 0)
        return fail(c, je, TLBF_EINVAL, "joint '%s': the ground cannot be a joint's child", jn);
    if (j->parent == j->child)
        return fail(c, je, TLBF_EINVAL, "joint '%s' connects body '%s' to itself", jn,
                    d->bodies[j->child].name);
    for (int i = 0; i < ji; ++i)
        if (d->joints[i].child == j->child)
            return fail(c, je, TLBF_EINVAL,
                        "joint '%s': body '%s' is already the child of joint '%s'", jn,
                        d->bodies[j->child].name, d->joints[i].name);

    /* coordinates, in the joint's order (its mobility order) */
    xmlNodePtr cs = child(je, "CoordinateSet");
    xmlNodePtr list = cs ? objects_of(cs) : child(je, "coordinates");
    use(list);
    int first = d->n_coords;
    for (xmlNodePtr ce = first_elem(list); ce; ce = next_elem(ce)) {
        if (!tag_is(ce, "Coordinate"))
            continue;
        if (j->n_coords >= 6)
            return fail(c, ce, TLBF_EINVAL, "joint '%s' has more than 6 coordinates", jn);
        int qi = -1;
        if ((rc = add_coordinate(c, ce, ji, &qi, &c->motion_given[j->n_coords])))
            return rc;
        /* d->joints may not move here (coords array only) */
        j->coords[j->n_coords++] = qi;
    }
    if (ti->n_coords >= 0 && j->n_coords != ti->n_coords)
        return fail(c, je, TLBF_EINVAL, "%s '%s' has %d coordinates; it needs %d", tag(je), jn,
                    j->n_coords, ti->n_coords);
    if (ti->type == TLBF_JOINT_CUSTOM && ti->n_coords > 0) {
        if ((rc = synthesize_axes(c, j)))
            return rc;
    } else if (ti->type == TLBF_JOINT_CUSTOM) {
        if (j->n_coords == 0)
            return fail(c, je, TLBF_EINVAL, "CustomJoint '%s' has no coordinates", jn);
        if ((rc = read_spatial_transform(c, je, j, first)))
            return rc;
    } else {
        for (int t = 0; t < j->n_coords; ++t) {
            tlbf_coordinate_desc *q = &d->coords[j->coords[t]];
            if (!c->motion_given[t])
                q->motion = (ti->type == TLBF_JOINT_FREE && t >= 3) ? TLBF_MOTION_TRANSLATIONAL
                                                                    : TLBF_MOTION_ROTATIONAL;
        }
    }
    return 0;
}

static int check_topology(osim_ctx *c)
{
    tlbf_model_desc *d = c->d;
    int *parent_joint = malloc((size_t)d->n_bodies * sizeof *parent_joint);
    if (!parent_joint)
        return oom(c);
    for (int b = 0; b < d->n_bodies; ++b)
        parent_joint[b] = -1;
    for (int i = 0; i < d->n_joints; ++i)
        parent_joint[d->joints[i].child] = i;
    int rc = 0;
    for (int b = 1; b < d->n_bodies && !rc; ++b) {
        if (parent_joint[b] < 0) {
            rc = fail(c, c->body_elem[b], TLBF_EINVAL,
                      "body '%s' has no joint (every body but the ground needs one)",
                      d->bodies[b].name);
            break;
        }
        int cur = b, steps = 0;
        while (cur != 0 && steps <= d->n_bodies) {
            cur = d->joints[parent_joint[cur]].parent;
            ++steps;
            if (cur != 0 && parent_joint[cur] < 0)
                break;
        }
        if (cur != 0) {
            const tlbf_joint_desc *j = &d->joints[parent_joint[b]];
            rc = tlbf_error_set(c->err, TLBF_EINVAL,
                                "%s:%d: joint '%s': body '%s' is not connected to the ground "
                                "(the joints form a cycle)",
                                c->src, j->loc.line, j->name, d->bodies[b].name);
        }
    }
    free(parent_joint);
    return rc;
}

/* --------------------------------------------------------- constraints */

static int read_constraints(osim_ctx *c)
{
    xmlNodePtr objs = objects_of(child(c->model, "ConstraintSet"));
    tlbf_model_desc *d = c->d;
    for (xmlNodePtr e = first_elem(objs); e; e = next_elem(e)) {
        char nm[256];
        name_of(e, nm, sizeof nm);
        int disabled = 0, enforced = 1, rc;
        if ((rc = get_bool(c, e, "isDisabled", &disabled, NULL)) ||
            (rc = get_bool(c, e, "isEnforced", &enforced, NULL)))
            return rc;
        int active = !disabled && enforced;
        if (!tag_is(e, "CoordinateCouplerConstraint")) {
            if (active)
                return fail(c, e, TLBF_EUNSUPPORTED,
                            "constraint '%s': <%s> is not supported (only "
                            "CoordinateCouplerConstraint is)",
                            nm, tag(e));
            use_tree(e);
            if ((rc = add_note(c, tag(e), e, "disabled <%s> '%s' ignored", tag(e), nm)))
                return rc;
            continue;
        }
        use(e);
        char dep[256];
        int found = 0;
        if ((rc = get_string(c, e, "dependent_coordinate_name", dep, sizeof dep, &found)))
            return rc;
        if (!found || !dep[0])
            return fail(c, e, TLBF_EINVAL, "constraint '%s' has no dependent_coordinate_name", nm);
        int qd = tlbf_model_find_coordinate(d, dep);
        if (qd < 0)
            return fail(c, child(e, "dependent_coordinate_name"), TLBF_EINVAL,
                        "constraint '%s': dependent coordinate '%s' not found", nm, dep);
        xmlNodePtr ie = prop(c, e, "independent_coordinate_names");
        if (!ie)
            return fail(c, e, TLBF_EINVAL, "constraint '%s' has no independent_coordinate_names",
                        nm);
        char names[6][256];
        int n = 0;
        if ((rc = split_names(c, ie, names, &n)))
            return rc;
        if (n == 0)
            return fail(c, ie, TLBF_EINVAL, "constraint '%s': no independent coordinates", nm);
        if (grow((void **)&d->couplings, &c->cap_couplings, d->n_couplings,
                 sizeof *d->couplings))
            return oom(c);
        tlbf_coupling_desc *k = &d->couplings[d->n_couplings];
        memset(k, 0, sizeof *k);
        if (!(k->name = dupstr(nm[0] ? nm : dep)))
            return oom(c);
        d->n_couplings++;
        k->dependent = qd;
        k->active = active;
        k->loc.line = (int)xmlGetLineNo(e);
        k->n_independent = n;
        for (int i = 0; i < n; ++i) {
            k->independent[i] = tlbf_model_find_coordinate(d, names[i]);
            if (k->independent[i] < 0)
                return fail(c, ie, TLBF_EINVAL,
                            "constraint '%s': independent coordinate '%s' not found", nm,
                            names[i]);
            if (k->independent[i] == qd)
                return fail(c, ie, TLBF_EINVAL,
                            "constraint '%s': coordinate '%s' depends on itself", nm, dep);
        }
        if ((rc = get_function(c, e, "coupled_coordinates_function", n, &k->function, &found)))
            return rc;
        if (!found)
            return fail(c, e, TLBF_EINVAL, "constraint '%s' has no coupled_coordinates_function",
                        nm);
        double s = 1.0;
        if ((rc = get_numbers(c, e, "scale_factor", &s, 1, NULL)))
            return rc;
        k->function.scale *= s;
    }
    return 0;
}

/* ------------------------------------------------------------- muscles */

static int coordinate_ref(osim_ctx *c, xmlNodePtr at, const char *ref, int *q)
{
    const char *nm = strrchr(ref, '/');
    nm = nm ? nm + 1 : ref;
    *q = tlbf_model_find_coordinate(c->d, nm);
    if (*q < 0)
        return fail(c, at, TLBF_EINVAL, "<%s>: coordinate '%s' not found", tag(at), ref);
    return 0;
}

/* The body and frame a path point is expressed in. */
static int point_frame(osim_ctx *c, xmlNodePtr pe, int *body, tlbf_frame_desc *f)
{
    char ref[512];
    int found = 0, rc;
    memset(f, 0, sizeof *f);
    if ((rc = get_string(c, pe, "body", ref, sizeof ref, &found)))
        return rc;
    if (found) {
        *body = tlbf_model_find_body(c->d, ref);
        if (*body < 0)
            return fail(c, child(pe, "body"), TLBF_EINVAL, "%s: body '%s' not found", tag(pe),
                        ref);
        return 0;
    }
    if ((rc = get_string(c, pe, "socket_parent_frame", ref, sizeof ref, &found)))
        return rc;
    if (!found)
        return fail(c, pe, TLBF_EINVAL, "<%s> names no body (body or socket_parent_frame)",
                    tag(pe));
    return frame_of_path(c, pe, child(pe, "socket_parent_frame"), ref, 0, body, f);
}

static int read_path_point(osim_ctx *c, xmlNodePtr pe, const char *muscle, int k,
                           tlbf_path_point_desc *p)
{
    int rc, found = 0;
    use(pe);
    const char *t = tag(pe);
    char nm[256];
    name_of(pe, nm, sizeof nm);
    if (!nm[0] || !strcmp(nm, "default"))
        snprintf(nm, sizeof nm, "%s-P%d", muscle, k + 1);
    if (!(p->name = dupstr(nm)))
        return oom(c);
    p->loc.line = (int)xmlGetLineNo(pe);
    p->coordinate = -1;
    for (int i = 0; i < 3; ++i)
        p->moving_coordinate[i] = -1;
    tlbf_frame_desc f;
    if ((rc = point_frame(c, pe, &p->body, &f)))
        return rc;
    double loc[3] = {0, 0, 0};
    if ((rc = get_numbers(c, pe, "location", loc, 3, NULL)))
        return rc;
    if (!strcmp(t, "PathPoint") || !strcmp(t, "ConditionalPathPoint")) {
        frame_apply(&f, loc, p->location);
        if (!strcmp(t, "PathPoint")) {
            p->type = TLBF_POINT_FIXED;
            return 0;
        }
        p->type = TLBF_POINT_CONDITIONAL;
        char ref[512];
        if ((rc = get_string(c, pe, "coordinate", ref, sizeof ref, &found)))
            return rc;
        if (!found && (rc = get_string(c, pe, "socket_coordinate", ref, sizeof ref, &found)))
            return rc;
        if (!found || !ref[0])
            return fail(c, pe, TLBF_EINVAL, "ConditionalPathPoint '%s' names no coordinate", nm);
        if ((rc = coordinate_ref(c, pe, ref, &p->coordinate)) ||
            (rc = get_numbers(c, pe, "range", p->range, 2, NULL)))
            return rc;
        return 0;
    }
    if (strcmp(t, "MovingPathPoint"))
        return fail(c, pe, TLBF_EUNSUPPORTED,
                    "muscle '%s': path point type <%s> is not supported (PathPoint, "
                    "ConditionalPathPoint, MovingPathPoint are)",
                    muscle, t);
    p->type = TLBF_POINT_MOVING;
    static const char *const fn[3] = {"x_location", "y_location", "z_location"};
    static const char *const cn[3] = {"x_coordinate", "y_coordinate", "z_coordinate"};
    static const char *const sn[3] = {"socket_x_coordinate", "socket_y_coordinate",
                                      "socket_z_coordinate"};
    int rotated = f.rotation_xyz[0] != 0.0 || f.rotation_xyz[1] != 0.0 || f.rotation_xyz[2] != 0.0;
    for (int a = 0; a < 3; ++a) {
        char ref[512];
        if ((rc = get_string(c, pe, cn[a], ref, sizeof ref, &found)))
            return rc;
        if (!found && (rc = get_string(c, pe, sn[a], ref, sizeof ref, &found)))
            return rc;
        int has_coord = found && ref[0];
        xmlNodePtr fe = function_elem(c, pe, fn[a], &rc);
        if (rc)
            return rc;
        if (fe && has_coord) {
            if ((rc = coordinate_ref(c, pe, ref, &p->moving_coordinate[a])))
                return rc;
            if ((rc = parse_function(c, fe, 1, &p->moving_function[a], 0)))
                return rc;
        } else {
            /* no function (or no coordinate): the location stays at <location> */
            if (fe)
                use_tree(fe);
            p->moving_coordinate[a] = -1;
            if ((rc = tlbf_function_make_constant(&p->moving_function[a], loc[a], c->err)))
                return rc;
        }
    }
    if (!is_identity_frame(&f)) {
        if (rotated)
            return fail(c, pe, TLBF_EUNSUPPORTED,
                        "MovingPathPoint '%s': its frame is rotated relative to its body; "
                        "not supported",
                        nm);
        for (int a = 0; a < 3; ++a)
            if (function_shift(&p->moving_function[a], f.translation[a]))
                return fail(c, pe, TLBF_EUNSUPPORTED,
                            "MovingPathPoint '%s': cannot offset its function", nm);
    }
    for (int a = 0; a < 3; ++a)
        p->location[a] = tlbf_function_value(&p->moving_function[a], (double[]){
                                                 p->moving_coordinate[a] >= 0
                                                     ? c->d->coords[p->moving_coordinate[a]]
                                                           .default_value
                                                     : 0.0});
    return 0;
}

static int read_path(osim_ctx *c, xmlNodePtr gp, tlbf_muscle_desc *m)
{
    use(gp);
    int rc;
    xmlNodePtr pps = child(gp, "PathPointSet");
    if (!pps)
        return fail(c, gp, TLBF_EINVAL, "muscle '%s': GeometryPath has no PathPointSet", m->name);
    xmlNodePtr objs = objects_of(pps);
    int n = 0;
    for (xmlNodePtr pe = first_elem(objs); pe; pe = next_elem(pe))
        ++n;
    if (n < 2)
        return fail(c, pps, TLBF_EINVAL, "muscle '%s': a path needs at least 2 points, has %d",
                    m->name, n);
    if (!(m->points = calloc((size_t)n, sizeof *m->points)))
        return oom(c);
    for (xmlNodePtr pe = first_elem(objs); pe; pe = next_elem(pe)) {
        if ((rc = read_path_point(c, pe, m->name, m->n_points, &m->points[m->n_points])))
            return (m->n_points++, rc); /* counted so that its strings are freed */
        m->n_points++;
    }
    xmlNodePtr pws = child(gp, "PathWrapSet");
    if (pws) {
        xmlNodePtr wobjs = objects_of(pws);
        int nw = 0;
        for (xmlNodePtr we = first_elem(wobjs); we; we = next_elem(we))
            ++nw;
        if (nw > 0 && !(m->wraps = calloc((size_t)nw, sizeof *m->wraps)))
            return oom(c);
        for (xmlNodePtr we = first_elem(wobjs); we; we = next_elem(we)) {
            if (!tag_is(we, "PathWrap"))
                return fail(c, we, TLBF_EUNSUPPORTED, "muscle '%s': <%s> in a PathWrapSet",
                            m->name, tag(we));
            use(we);
            tlbf_path_wrap_desc *w = &m->wraps[m->n_wraps++];
            w->range[0] = w->range[1] = -1;
            char on[256], meth[64];
            int found = 0;
            if ((rc = get_string(c, we, "wrap_object", on, sizeof on, &found)))
                return rc;
            w->wrap_object = tlbf_model_find_wrap_object(c->d, on);
            if (w->wrap_object < 0)
                return fail(c, we, TLBF_EINVAL, "muscle '%s': wrap object '%s' not found",
                            m->name, on);
            if ((rc = get_string(c, we, "method", meth, sizeof meth, &found)))
                return rc;
            for (char *p = meth; *p; ++p)
                *p = (char)tolower((unsigned char)*p);
            if (meth[0] && strcmp(meth, "hybrid") && strcmp(meth, "midpoint") &&
                strcmp(meth, "axial"))
                return fail(c, we, TLBF_EINVAL,
                            "muscle '%s': wrap method '%s' is not hybrid, midpoint or axial",
                            m->name, meth);
            if (!(w->method = dupstr(meth)))
                return oom(c);
            double r[2] = {-1, -1};
            if ((rc = get_numbers(c, we, "range", r, 2, NULL)))
                return rc;
            for (int i = 0; i < 2; ++i) {
                if (r[i] != floor(r[i]) || r[i] < -1 || r[i] > m->n_points)
                    return fail(c, we, TLBF_EINVAL,
                                "muscle '%s': wrap range %g %g is not -1 -1 or a range of its "
                                "%d points",
                                m->name, r[0], r[1], m->n_points);
                w->range[i] = (int)r[i];
            }
        }
    }
    return 0;
}

static int is_numeric_scalar(xmlNodePtr p, double *v)
{
    if (first_elem(p))
        return 0;
    char *s = text_of(p);
    if (!s)
        return 0;
    double tmp[2];
    int n = parse_numbers(s, tmp, 2);
    free(s);
    if (n != 1 || !isfinite(tmp[0]))
        return 0;
    *v = tmp[0];
    return 1;
}

static int add_param(osim_ctx *c, tlbf_muscle_desc *m, const char *name, double v)
{
    for (int i = 0; i < m->n_params; ++i)
        if (!strcmp(m->params[i].name, name))
            return 0; /* the muscle's own value came first */
    tlbf_param *np = realloc(m->params, (size_t)(m->n_params + 1) * sizeof *np);
    if (!np)
        return oom(c);
    m->params = np;
    if (!(np[m->n_params].name = dupstr(name)))
        return oom(c);
    np[m->n_params++].value = v;
    return 0;
}

/* Scalar properties and unmapped objects of a muscle (holder: the muscle or
 * its <defaults> object). */
static int muscle_properties(osim_ctx *c, xmlNodePtr me, xmlNodePtr holder, tlbf_muscle_desc *m)
{
    static const char *const mapped[] = {"max_isometric_force", "optimal_fiber_length",
                                         "tendon_slack_length", "pennation_angle",
                                         "pennation_angle_at_optimal", "max_contraction_velocity",
                                         "GeometryPath", "isDisabled", "appliesForce"};
    /* display or bookkeeping only */
    static const char *const cosmetic[] = {"Appearance", "groups", "display_preference"};
    for (xmlNodePtr p = first_elem(holder); p; p = next_elem(p)) {
        int skip = 0;
        for (size_t i = 0; i < sizeof mapped / sizeof mapped[0]; ++i)
            if (!strcmp(tag(p), mapped[i]))
                skip = 1;
        for (size_t i = 0; i < sizeof cosmetic / sizeof cosmetic[0]; ++i)
            if (!strcmp(tag(p), cosmetic[i]))
                skip = 1, use_tree(p);
        if (skip)
            continue;
        use_tree(p);
        double v;
        if (is_numeric_scalar(p, &v)) {
            if (!strcmp(m->class_name, "PathActuator") && !strcmp(tag(p), "optimal_force"))
                continue;
            int rc = add_param(c, m, tag(p), v);
            if (rc)
                return rc;
        } else {
            char key[256];
            snprintf(key, sizeof key, "%s/%s", tag(me), tag(p));
            int rc = add_note(c, key, p,
                              "<%s> of %s muscles not imported (tlbf_muscle_desc holds "
                              "scalar parameters only, not curves or objects)",
                              tag(p), tag(me));
            if (rc)
                return rc;
        }
    }
    return 0;
}

static int read_muscle(osim_ctx *c, xmlNodePtr me, xmlNodePtr gp)
{
    tlbf_model_desc *d = c->d;
    char nm[256];
    name_of(me, nm, sizeof nm);
    if (!nm[0])
        return fail(c, me, TLBF_EINVAL, "<%s> has no name", tag(me));
    int disabled = 0, applies = 1, rc;
    if ((rc = get_bool(c, me, "isDisabled", &disabled, NULL)) ||
        (rc = get_bool(c, me, "appliesForce", &applies, NULL)))
        return rc;
    if (disabled || !applies) {
        use_tree(me);
        return add_note(c, "disabled-muscle", me, "disabled %s '%s' not imported", tag(me), nm);
    }
    use(me);
    if (tlbf_model_find_muscle(d, nm) >= 0)
        return fail(c, me, TLBF_EINVAL, "muscle name '%s' is used twice", nm);
    if (grow((void **)&d->muscles, &c->cap_muscles, d->n_muscles,
             sizeof *d->muscles))
        return oom(c);
    tlbf_muscle_desc *m = &d->muscles[d->n_muscles];
    memset(m, 0, sizeof *m);
    if (!(m->name = dupstr(nm)) || !(m->class_name = dupstr(tag(me))))
        return (d->n_muscles++, oom(c));
    d->n_muscles++;
    m->loc.line = (int)xmlGetLineNo(me);
    int is_pa = !strcmp(tag(me), "PathActuator");
    if (is_pa) {
        m->max_isometric_force = 1.0; /* OpenSim's default optimal_force */
        if ((rc = get_numbers(c, me, "optimal_force", &m->max_isometric_force, 1, NULL)))
            return rc;
    } else {
        static const char *const req[3] = {"max_isometric_force", "optimal_fiber_length",
                                           "tendon_slack_length"};
        double *dst[3] = {&m->max_isometric_force, &m->optimal_fiber_length,
                          &m->tendon_slack_length};
        for (int i = 0; i < 3; ++i)
            if ((rc = get_required(c, me, req[i], dst[i], 1)))
                return rc;
        int found = 0;
        if ((rc = get_numbers(c, me, "pennation_angle_at_optimal", &m->pennation_angle, 1,
                              &found)))
            return rc;
        if (!found && (rc = get_numbers(c, me, "pennation_angle", &m->pennation_angle, 1, NULL)))
            return rc;
        m->max_contraction_velocity = 10.0; /* OpenSim's default */
        if ((rc = get_numbers(c, me, "max_contraction_velocity", &m->max_contraction_velocity, 1,
                              NULL)))
            return rc;
    }
    if ((rc = read_path(c, gp, m)))
        return rc;
    if ((rc = muscle_properties(c, me, me, m)))
        return rc;
    if (c->defaults) {
        xmlNodePtr def = child(c->defaults, tag(me));
        if (def && (rc = muscle_properties(c, me, def, m)))
            return rc;
    }
    return 0;
}

static int read_forces(osim_ctx *c)
{
    xmlNodePtr objs = objects_of(child(c->model, "ForceSet"));
    for (xmlNodePtr e = first_elem(objs); e; e = next_elem(e)) {
        xmlNodePtr gp = child(e, "GeometryPath");
        int rc;
        if (gp) {
            if ((rc = read_muscle(c, e, gp)))
                return rc;
        } else {
            use_tree(e);
            if ((rc = add_note(c, tag(e), e,
                               "<%s> ignored (a force element that is not a muscle or path "
                               "actuator: tlbf does not apply it)",
                               tag(e))))
                return rc;
        }
    }
    return 0;
}

/* ------------------------------------------------ the final walk: notes */

static const char *const cosmetic_tags[] = {
    "color", "opacity", "display_preference", "show_axes", "texture_file", "Appearance",
    "FrameGeometry", "groups", "ObjectGroup", "keys", "VisibleObject", "defaults",
    "length_units", "force_units", "credits", "publications", "gravity", "socket_frame",
    "input_transform", "representation", "SurfaceProperties"};

static const char *reason_for(const char *t)
{
    if (!strcmp(t, "MarkerSet") || !strcmp(t, "Marker"))
        return "markers are not used by tlbf";
    if (!strcmp(t, "ControllerSet"))
        return "controllers are not used by tlbf";
    if (!strcmp(t, "ProbeSet"))
        return "probes are not used by tlbf";
    if (!strcmp(t, "ContactGeometrySet"))
        return "contact geometry is not used by tlbf";
    if (!strcmp(t, "ComponentSet") || !strcmp(t, "components"))
        return "extra components are not read by tlbf";
    if (!strcmp(t, "Mesh") || !strcmp(t, "attached_geometry") || !strcmp(t, "Sphere") ||
        !strcmp(t, "Cylinder") || !strcmp(t, "Brick") || !strcmp(t, "Ellipsoid"))
        return "display geometry other than body meshes is not imported";
    return "not supported by the tlbf .osim reader";
}

/* A set whose <objects> holds nothing is empty: no note. */
static int is_empty_set(xmlNodePtr e)
{
    const char *t = tag(e);
    size_t n = strlen(t);
    if (n < 3 || strcmp(t + n - 3, "Set"))
        return 0;
    for (xmlNodePtr k = first_elem(e); k; k = next_elem(k)) {
        if (!strcmp(tag(k), "objects")) {
            if (first_elem(k))
                return 0;
        } else if (strcmp(tag(k), "groups")) {
            return 0;
        }
    }
    return 1;
}

static int walk_unused(osim_ctx *c, xmlNodePtr e, int depth)
{
    for (xmlNodePtr k = first_elem(e); k; k = next_elem(k)) {
        if (k->_private == USED_TREE)
            continue;
        if (k->_private == USED_NODE) {
            if (depth < 200) {
                int rc = walk_unused(c, k, depth + 1);
                if (rc)
                    return rc;
            }
            continue;
        }
        int cosmetic = 0;
        for (size_t i = 0; i < sizeof cosmetic_tags / sizeof cosmetic_tags[0]; ++i)
            if (!strcmp(tag(k), cosmetic_tags[i]))
                cosmetic = 1;
        if (cosmetic || is_empty_set(k))
            continue;
        char key[300];
        snprintf(key, sizeof key, "%s", tag(k));
        int rc;
        if (e == c->model)
            rc = add_note(c, key, k, "<%s> ignored (%s)", tag(k), reason_for(tag(k)));
        else
            rc = add_note(c, key, k, "<%s> in <%s> ignored (%s)", tag(k), tag(e),
                          reason_for(tag(k)));
        if (rc)
            return rc;
    }
    return 0;
}

/* ------------------------------------------------------------- the model */

static int add_metadata(osim_ctx *c, const char *key, const char *value)
{
    tlbf_model_desc *d = c->d;
    char **k = realloc(d->metadata_keys, (size_t)(d->n_metadata + 1) * sizeof *k);
    if (!k)
        return oom(c);
    d->metadata_keys = k;
    char **v = realloc(d->metadata_values, (size_t)(d->n_metadata + 1) * sizeof *v);
    if (!v)
        return oom(c);
    d->metadata_values = v;
    k[d->n_metadata] = dupstr(key);
    v[d->n_metadata] = dupstr(value);
    if (!k[d->n_metadata] || !v[d->n_metadata]) {
        free(k[d->n_metadata]);
        free(v[d->n_metadata]);
        return oom(c);
    }
    d->n_metadata++;
    return 0;
}

static int read_units(osim_ctx *c)
{
    char u[64];
    int found = 0, rc;
    if ((rc = get_string(c, c->model, "length_units", u, sizeof u, &found)))
        return rc;
    if (found && u[0] && strcmp(u, "meters") && strcmp(u, "m") && strcmp(u, "meter"))
        return fail(c, child(c->model, "length_units"), TLBF_EUNSUPPORTED,
                    "length_units '%s': only meters are supported", u);
    if ((rc = get_string(c, c->model, "force_units", u, sizeof u, &found)))
        return rc;
    if (found && u[0] && strcmp(u, "N") && strcmp(u, "newtons") && strcmp(u, "Newtons"))
        return fail(c, child(c->model, "force_units"), TLBF_EUNSUPPORTED,
                    "force_units '%s': only N is supported", u);
    return 0;
}

static int read_model(osim_ctx *c)
{
    tlbf_model_desc *d = c->d;
    xmlNodePtr m = c->model;
    int rc;
    use(m);
    c->defaults = child(m, "defaults");
    use_tree(c->defaults);
    if ((rc = read_units(c)))
        return rc;
    d->gravity[0] = 0.0;
    d->gravity[1] = -9.80665;
    d->gravity[2] = 0.0;
    if ((rc = get_numbers(c, m, "gravity", d->gravity, 3, NULL)))
        return rc;
    static const char *const meta[] = {"credits", "publications"};
    for (int i = 0; i < 2; ++i) {
        xmlNodePtr p = prop(c, m, meta[i]);
        if (p) {
            char *s = text_of(p);
            if (!s)
                return oom(c);
            rc = s[0] ? add_metadata(c, meta[i], s) : 0;
            free(s);
            if (rc)
                return rc;
        }
    }
    char ver[32];
    snprintf(ver, sizeof ver, "%d", c->version);
    if ((rc = add_metadata(c, "opensim_document_version", ver)))
        return rc;

    /* bodies */
    if (grow((void **)&c->body_elem, &c->cap_body_elem, 0, sizeof *c->body_elem))
        return oom(c);
    if (!(c->v3_joint = calloc((size_t)c->cap_body_elem, sizeof *c->v3_joint)))
        return oom(c);
    c->cap_bodies = d->n_bodies; /* bodies[] as allocated by tlbf_model_desc_init */
    xmlNodePtr ground = child(m, "Ground");
    int v4 = ground != NULL || child(m, "JointSet") != NULL;
    xmlNodePtr bs = child(m, "BodySet");
    xmlNodePtr bobjs = objects_of(bs);
    if (!v4) {
        for (xmlNodePtr b = first_elem(bobjs); b; b = next_elem(b)) {
            char nm[256];
            name_of(b, nm, sizeof nm);
            if (tag_is(b, "Body") && !strcmp(nm, "ground"))
                ground = b;
        }
        if (!ground)
            return fail(c, bs ? bs : m, TLBF_EINVAL, "no body named 'ground'");
    }
    if ((rc = read_ground(c, ground, v4)))
        return rc;
    for (xmlNodePtr b = first_elem(bobjs); b; b = next_elem(b)) {
        if (b == ground)
            continue;
        if (!tag_is(b, "Body"))
            return fail(c, b, TLBF_EUNSUPPORTED, "<%s> in the BodySet is not supported", tag(b));
        use(b);
        char nm[256];
        name_of(b, nm, sizeof nm);
        if (!nm[0])
            return fail(c, b, TLBF_EINVAL, "Body has no name");
        if (v4 && !strcmp(nm, d->bodies[0].name))
            return fail(c, b, TLBF_EINVAL, "body name '%s' is the ground's", nm);
        if ((rc = add_body(c, b, nm, v4)))
            return rc;
    }

    /* joints */
    if (v4) {
        xmlNodePtr jobjs = objects_of(child(m, "JointSet"));
        for (xmlNodePtr j = first_elem(jobjs); j; j = next_elem(j))
            if ((rc = read_joint(c, j, -1)))
                return rc;
    } else {
        for (int b = 1; b < d->n_bodies; ++b) {
            if (!c->v3_joint[b])
                continue;
            if ((rc = read_joint(c, c->v3_joint[b], b)))
                return rc;
        }
    }
    if ((rc = check_topology(c)))
        return rc;
    if ((rc = read_constraints(c)))
        return rc;
    if ((rc = read_forces(c)))
        return rc;
    return walk_unused(c, m, 0);
}

/* ------------------------------------------------------------ entry points */

static void quiet_generic(void *ctx, const char *msg, ...)
{
    (void)ctx;
    (void)msg;
}

static void quiet_structured(void *ctx, xmlErrorPtr e)
{
    (void)ctx;
    (void)e;
}

static void set_source(osim_ctx *c, const char *name)
{
    const char *base = name ? strrchr(name, '/') : NULL;
    snprintf(c->src, sizeof c->src, "%s", base ? base + 1 : (name && *name ? name : "<memory>"));
}

static int read_doc(osim_ctx *c, const char *buf, size_t len, const char *path)
{
    /* libxml2 2.9 reports through per-thread global handlers: silence them
     * for this parse and restore them after. */
    xmlGenericErrorFunc old_generic = xmlGenericError;
    void *old_generic_ctx = xmlGenericErrorContext;
    xmlStructuredErrorFunc old_structured = xmlStructuredError;
    void *old_structured_ctx = xmlStructuredErrorContext;
    xmlSetGenericErrorFunc(NULL, quiet_generic);
    xmlSetStructuredErrorFunc(NULL, quiet_structured);

    int rc = 0;
    xmlParserCtxtPtr px = xmlNewParserCtxt();
    if (!px) {
        rc = oom(c);
        goto out;
    }
    const int options = XML_PARSE_NONET | XML_PARSE_BIG_LINES | XML_PARSE_NOERROR |
                        XML_PARSE_NOWARNING;
    if (path)
        c->doc = xmlCtxtReadFile(px, path, NULL, options);
    else if (len > (size_t)INT32_MAX)
        c->doc = NULL;
    else
        c->doc = xmlCtxtReadMemory(px, buf, (int)len, NULL, NULL, options);
    if (!c->doc || !px->wellFormed) {
        xmlErrorPtr e = xmlCtxtGetLastError(px);
        if (path && e && e->domain == XML_FROM_IO)
            rc = tlbf_error_set(c->err, TLBF_EIO, "%s: cannot read the file", path);
        else if (e && e->message) {
            char msg[512];
            snprintf(msg, sizeof msg, "%s", e->message);
            size_t n = strlen(msg);
            while (n > 0 && (msg[n - 1] == '\n' || msg[n - 1] == ' '))
                msg[--n] = '\0';
            rc = tlbf_error_set(c->err, TLBF_EPARSE, "%s:%d: malformed XML: %s", c->src,
                                e->line, msg);
        } else {
            rc = tlbf_error_set(c->err, TLBF_EPARSE, "%s: malformed or empty XML", c->src);
        }
        if (c->doc) {
            xmlFreeDoc(c->doc);
            c->doc = NULL;
        }
    }
    xmlFreeParserCtxt(px);
out:
    xmlSetGenericErrorFunc(old_generic_ctx, old_generic);
    xmlSetStructuredErrorFunc(old_structured_ctx, old_structured);
    return rc;
}

static int read_osim(const char *buf, size_t len, const char *path, const char *source_name,
                     const tlbf_osim_options *opt, tlbf_model_desc *out, tlbf_notes *notes,
                     tlbf_error *err)
{
    if (!out)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_model_read_osim: NULL model");
    memset(out, 0, sizeof *out);
    if (notes) {
        notes->count = 0;
        notes->lines = NULL;
    }
    if (!path && !buf)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_model_read_osim_memory: NULL buffer");
    tlbf_error_clear(err);
    osim_ctx c;
    memset(&c, 0, sizeof c);
    set_source(&c, source_name ? source_name : path);
    c.strict = opt ? opt->strict : 0;
    c.err = err;
    tlbf_model_desc d;
    memset(&d, 0, sizeof d);
    c.d = &d;
    int rc = read_doc(&c, buf, len, path);
    if (rc)
        return rc;
    xmlNodePtr root = xmlDocGetRootElement(c.doc);
    xmlNodePtr model = NULL;
    if (root && tag_is(root, "OpenSimDocument")) {
        const char *v = attr(root, "Version");
        c.version = v ? atoi(v) : 0;
        model = child(root, "Model");
        if (!model) {
            rc = fail(&c, root, TLBF_EINVAL, "<OpenSimDocument> holds no <Model>");
            goto done;
        }
    } else if (root && tag_is(root, "Model")) {
        model = root;
    } else {
        rc = fail(&c, root, TLBF_EINVAL, "not an OpenSim model (root element <%s>)",
                  root ? tag(root) : "none");
        goto done;
    }
    c.model = model;
    char mname[256];
    name_of(model, mname, sizeof mname);
    if ((rc = tlbf_model_desc_init(&d, mname, err)))
        goto done;
    free(d.source);
    d.source = dupstr(path ? path : (source_name ? source_name : ""));
    if (!d.source) {
        rc = oom(&c);
        goto done;
    }
    if ((rc = read_model(&c)))
        goto done;

    /* notes: one line per kind */
    if (c.n_notes > 0) {
        tlbf_notes tmp = {0, NULL};
        tmp.lines = calloc((size_t)c.n_notes, sizeof *tmp.lines);
        if (!tmp.lines) {
            rc = oom(&c);
            goto done;
        }
        for (int i = 0; i < c.n_notes; ++i) {
            const note_kind *k = &c.notes[i];
            char line[1200];
            if (k->count > 1)
                snprintf(line, sizeof line, "%s [%d such elements]", k->text, k->count);
            else
                snprintf(line, sizeof line, "%s", k->text);
            if (!(tmp.lines[i] = dupstr(line))) {
                tmp.count = i;
                tlbf_notes_free(&tmp);
                rc = oom(&c);
                goto done;
            }
        }
        tmp.count = c.n_notes;
        if (c.strict) {
            rc = tlbf_error_set(err, TLBF_EUNSUPPORTED,
                                "%s (--strict: %d kind%s of element not imported; the first "
                                "is shown)",
                                tmp.lines[0], tmp.count, tmp.count == 1 ? "" : "s");
        }
        if (notes)
            *notes = tmp;
        else
            tlbf_notes_free(&tmp);
        if (rc)
            goto done;
    }
done:
    free_note_kinds(&c);
    free(c.body_elem);
    free(c.v3_joint);
    if (c.doc)
        xmlFreeDoc(c.doc);
    if (rc) {
        if (d.bodies || d.name)
            tlbf_model_desc_free(&d);
        if (notes && c.strict == 0) {
            /* keep notes only for a successful read or a --strict failure */
            tlbf_notes_free(notes);
        }
        memset(out, 0, sizeof *out);
        return rc;
    }
    *out = d;
    return 0;
}

int tlbf_model_read_osim(const char *path, const tlbf_osim_options *opt, tlbf_model_desc *d,
                         tlbf_notes *notes, tlbf_error *err)
{
    if (!path)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_model_read_osim: NULL path");
    FILE *f = fopen(path, "rb");
    if (!f)
        return tlbf_error_set(err, TLBF_EIO, "%s: cannot open the file", path);
    fclose(f);
    return read_osim(NULL, 0, path, path, opt, d, notes, err);
}

int tlbf_model_read_osim_memory(const char *buf, size_t len, const char *source_name,
                                const tlbf_osim_options *opt, tlbf_model_desc *d,
                                tlbf_notes *notes, tlbf_error *err)
{
    return read_osim(buf, len, NULL, source_name, opt, d, notes, err);
}
