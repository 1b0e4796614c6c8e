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
 * The reader is split by concern: osim_xml.c (XML access, numbers, notes,
 * frames, functions), osim_joints.c (bodies, joints, coordinates,
 * constraints, geometry), osim_forces.c (muscles and their paths) and this
 * file (the model walk, the final note walk and the entry points). */
#include "osim_internal.h"

#include <libxml/parser.h>
#include <libxml/xmlerror.h>

#include <ctype.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------ the final walk: notes */

static const char *const cosmetic_tags[] = {"color",
                                            "opacity",
                                            "display_preference",
                                            "show_axes",
                                            "texture_file",
                                            "Appearance",
                                            "FrameGeometry",
                                            "groups",
                                            "ObjectGroup",
                                            "keys",
                                            "VisibleObject",
                                            "defaults",
                                            "length_units",
                                            "force_units",
                                            "credits",
                                            "publications",
                                            "gravity",
                                            "socket_frame",
                                            "input_transform",
                                            "representation",
                                            "SurfaceProperties"};

static const char *reason_for(const char *t)
{
    if (!strcmp(t, "MarkerSet") || !strcmp(t, "Marker")) return "markers are not used by tlbf";
    if (!strcmp(t, "ControllerSet")) return "controllers are not used by tlbf";
    if (!strcmp(t, "ProbeSet")) return "probes are not used by tlbf";
    if (!strcmp(t, "ContactGeometrySet")) return "contact geometry is not used by tlbf";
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
    const char *t = osim_tag(e);
    size_t n = strlen(t);
    if (n < 3 || strcmp(t + n - 3, "Set")) return 0;
    for (xmlNodePtr k = osim_first_elem(e); k; k = osim_next_elem(k)) {
        if (!strcmp(osim_tag(k), "objects")) {
            if (osim_first_elem(k)) return 0;
        } else if (strcmp(osim_tag(k), "groups")) {
            return 0;
        }
    }
    return 1;
}

static int walk_unused(osim_ctx *c, xmlNodePtr e, int depth)
{
    for (xmlNodePtr k = osim_first_elem(e); k; k = osim_next_elem(k)) {
        if (k->_private == USED_TREE) continue;
        if (k->_private == USED_NODE) {
            if (depth < 200) {
                int rc = walk_unused(c, k, depth + 1);
                if (rc) return rc;
            }
            continue;
        }
        int cosmetic = 0;
        for (size_t i = 0; i < sizeof cosmetic_tags / sizeof cosmetic_tags[0]; ++i)
            if (!strcmp(osim_tag(k), cosmetic_tags[i])) cosmetic = 1;
        if (cosmetic || is_empty_set(k)) continue;
        char key[300];
        snprintf(key, sizeof key, "%s", osim_tag(k));
        int rc;
        if (e == c->model)
            rc =
                osim_add_note(c, key, k, "<%s> ignored (%s)", osim_tag(k), reason_for(osim_tag(k)));
        else
            rc = osim_add_note(c, key, k, "<%s> in <%s> ignored (%s)", osim_tag(k), osim_tag(e),
                               reason_for(osim_tag(k)));
        if (rc) return rc;
    }
    return 0;
}

/* ------------------------------------------------------------- the model */

static int add_metadata(osim_ctx *c, const char *key, const char *value)
{
    const int rc = tlbf_model_add_metadata(c->d, key, value, c->err);
    return rc < 0 ? rc : 0;
}

static int read_units(osim_ctx *c)
{
    char u[64];
    int found = 0, rc;
    if ((rc = osim_get_string(c, c->model, "length_units", u, sizeof u, &found))) return rc;
    if (found && u[0] && strcmp(u, "meters") && strcmp(u, "m") && strcmp(u, "meter"))
        return osim_fail(c, osim_child(c->model, "length_units"), TLBF_EUNSUPPORTED,
                         "length_units '%s': only meters are supported", u);
    if ((rc = osim_get_string(c, c->model, "force_units", u, sizeof u, &found))) return rc;
    if (found && u[0] && strcmp(u, "N") && strcmp(u, "newtons") && strcmp(u, "Newtons"))
        return osim_fail(c, osim_child(c->model, "force_units"), TLBF_EUNSUPPORTED,
                         "force_units '%s': only N is supported", u);
    return 0;
}

static int read_model(osim_ctx *c)
{
    tlbf_model_desc *d = c->d;
    xmlNodePtr m = c->model;
    int rc;
    osim_use(m);
    c->defaults = osim_child(m, "defaults");
    osim_use_tree(c->defaults);
    if ((rc = read_units(c))) return rc;
    /* absent: the description's default, OpenSim's 9.80665 m/s^2 down y */
    if ((rc = osim_get_numbers(c, m, "gravity", d->gravity, 3, NULL))) return rc;
    static const char *const meta[] = {"credits", "publications"};
    for (int i = 0; i < 2; ++i) {
        xmlNodePtr p = osim_prop(c, m, meta[i]);
        if (p) {
            char *s = osim_text_of(p);
            if (!s) return osim_oom(c);
            rc = s[0] ? add_metadata(c, meta[i], s) : 0;
            free(s);
            if (rc) return rc;
        }
    }
    char ver[32];
    snprintf(ver, sizeof ver, "%d", c->version);
    if ((rc = add_metadata(c, "opensim_document_version", ver))) return rc;

    /* bodies */
    if (tlbf_array_reserve((void **)&c->body_elem, &c->cap_body_elem, 1, sizeof *c->body_elem) ||
        tlbf_array_reserve((void **)&c->v3_joint, &c->cap_v3_joint, 1, sizeof *c->v3_joint))
        return osim_oom(c);
    xmlNodePtr ground = osim_child(m, "Ground");
    int v4 = ground != NULL || osim_child(m, "JointSet") != NULL;
    xmlNodePtr bs = osim_child(m, "BodySet");
    xmlNodePtr bobjs = osim_objects_of(bs);
    if (!v4) {
        for (xmlNodePtr b = osim_first_elem(bobjs); b; b = osim_next_elem(b)) {
            char nm[256];
            osim_name_of(b, nm, sizeof nm);
            if (osim_tag_is(b, "Body") && !strcmp(nm, "ground")) ground = b;
        }
        if (!ground) return osim_fail(c, bs ? bs : m, TLBF_EINVAL, "no body named 'ground'");
    }
    if ((rc = osim_read_ground(c, ground, v4))) return rc;
    for (xmlNodePtr b = osim_first_elem(bobjs); b; b = osim_next_elem(b)) {
        if (b == ground) continue;
        if (!osim_tag_is(b, "Body"))
            return osim_fail(c, b, TLBF_EUNSUPPORTED, "<%s> in the BodySet is not supported",
                             osim_tag(b));
        osim_use(b);
        char nm[256];
        osim_name_of(b, nm, sizeof nm);
        if (!nm[0]) return osim_fail(c, b, TLBF_EINVAL, "Body has no name");
        if (v4 && !strcmp(nm, d->bodies[0].name))
            return osim_fail(c, b, TLBF_EINVAL, "body name '%s' is the ground's", nm);
        if ((rc = osim_add_body(c, b, nm, v4))) return rc;
    }

    /* joints */
    if (v4) {
        xmlNodePtr jobjs = osim_objects_of(osim_child(m, "JointSet"));
        for (xmlNodePtr j = osim_first_elem(jobjs); j; j = osim_next_elem(j))
            if ((rc = osim_read_joint(c, j, -1))) return rc;
    } else {
        for (int b = 1; b < d->n_bodies; ++b) {
            if (!c->v3_joint[b]) continue;
            if ((rc = osim_read_joint(c, c->v3_joint[b], b))) return rc;
        }
    }
    if ((rc = osim_check_topology(c))) return rc;
    if ((rc = osim_read_constraints(c))) return rc;
    if ((rc = osim_read_forces(c))) return rc;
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

int osim_read_doc(osim_ctx *c, const char *buf, size_t len, const char *path)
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
        rc = osim_oom(c);
        goto out;
    }
    const int options =
        XML_PARSE_NONET | XML_PARSE_BIG_LINES | XML_PARSE_NOERROR | XML_PARSE_NOWARNING;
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
            rc = tlbf_error_set(c->err, TLBF_EPARSE, "%s:%d: malformed XML: %s", c->src, e->line,
                                msg);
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

/* Version attribute of <OpenSimDocument>: absent is accepted (version 0, as
 * for a bare <Model>); present, it must be a decimal integer in the range
 * this reader knows. */
int osim_read_version(osim_ctx *c, xmlNodePtr root)
{
    const char *v = osim_attr(root, "Version");
    c->version = 0;
    if (!v) return 0;
    const char *p = v;
    while (isspace((unsigned char)*p))
        ++p;
    long n = 0;
    int digits = 0;
    for (; isdigit((unsigned char)*p); ++p, ++digits)
        if (n < 1000000) /* beyond, the value is out of range anyway */
            n = 10 * n + (*p - '0');
    while (isspace((unsigned char)*p))
        ++p;
    if (digits == 0 || *p)
        return osim_fail(c, root, TLBF_EPARSE,
                         "<OpenSimDocument> Version '%.40s' is not a number (10902 to 40000 "
                         "are read)",
                         v);
    if (n < 10902 || n > 40000)
        return osim_fail(c, root, TLBF_EUNSUPPORTED,
                         "<OpenSimDocument> Version %.40s is outside the versions this reader "
                         "knows (10902 to 40000)",
                         v);
    c->version = (int)n;
    return 0;
}

/* The <Model> element of the document, its version read. */
static int find_model(osim_ctx *c, xmlNodePtr *model)
{
    xmlNodePtr root = xmlDocGetRootElement(c->doc);
    *model = NULL;
    if (root && osim_tag_is(root, "OpenSimDocument")) {
        int rc = osim_read_version(c, root);
        if (rc) return rc;
        *model = osim_child(root, "Model");
        if (!*model) return osim_fail(c, root, TLBF_EINVAL, "<OpenSimDocument> holds no <Model>");
        return 0;
    }
    if (root && osim_tag_is(root, "Model")) {
        *model = root;
        return 0;
    }
    return osim_fail(c, root, TLBF_EINVAL, "not an OpenSim model (root element <%s>)",
                     root ? osim_tag(root) : "none");
}

/* The aggregated notes as lines ("... [3 such elements]"); with strict the
 * first is the error. */
static int collect_notes(osim_ctx *c, tlbf_notes *out)
{
    for (int i = 0; i < c->n_notes; ++i) {
        const note_kind *k = &c->notes[i];
        int rc = k->count > 1 ? tlbf_notes_add(out, "%s [%d such elements]", k->text, k->count)
                              : tlbf_notes_add(out, "%s", k->text);
        if (rc) return osim_oom(c);
    }
    if (c->strict && c->n_notes > 0)
        return tlbf_error_set(c->err, TLBF_EUNSUPPORTED,
                              "%.800s (--strict: %d kind%s of element not imported; the first "
                              "is shown)",
                              out->lines[0], c->n_notes, c->n_notes == 1 ? "" : "s");
    return 0;
}

static int read_osim(const char *buf, size_t len, const char *path, const char *source_name,
                     const tlbf_osim_options *opt, tlbf_model_desc *out, tlbf_notes *notes,
                     tlbf_error *err)
{
    if (!out) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_model_read_osim: NULL model");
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
    /* messages name the file as the caller gave it */
    const char *name = source_name ? source_name : path;
    c.src = name && name[0] ? name : "<memory>";
    c.strict = opt ? opt->strict : 0;
    c.err = err;
    tlbf_model_desc d;
    memset(&d, 0, sizeof d);
    c.d = &d;
    tlbf_notes collected = {0, NULL};
    int rc = osim_read_doc(&c, buf, len, path);
    if (rc) return rc;
    xmlNodePtr model = NULL;
    if ((rc = find_model(&c, &model))) goto done;
    c.model = model;
    char mname[256];
    osim_name_of(model, mname, sizeof mname);
    if ((rc = tlbf_model_desc_init(&d, mname, err))) goto done;
    free(d.source);
    d.source = tlbf_strdup(path ? path : (source_name ? source_name : ""));
    if (!d.source) {
        rc = osim_oom(&c);
        goto done;
    }
    if ((rc = read_model(&c))) goto done;
    rc = collect_notes(&c, &collected);
done:
    osim_free_note_kinds(&c);
    free(c.body_elem);
    free(c.v3_joint);
    if (c.doc) xmlFreeDoc(c.doc);
    /* notes are kept for a successful read or a --strict failure */
    if (notes && (rc == 0 || (c.strict && rc == TLBF_EUNSUPPORTED && collected.count > 0)))
        *notes = collected;
    else
        tlbf_notes_free(&collected);
    if (rc) {
        if (d.bodies || d.name) tlbf_model_desc_free(&d);
        memset(out, 0, sizeof *out);
        return rc;
    }
    *out = d;
    return 0;
}

int tlbf_model_read_osim(const char *path, const tlbf_osim_options *opt, tlbf_model_desc *d,
                         tlbf_notes *notes, tlbf_error *err)
{
    if (!path) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_model_read_osim: NULL path");
    if (d) memset(d, 0, sizeof *d);
    if (notes) {
        notes->count = 0;
        notes->lines = NULL;
    }
    int rc = tlbf_check_input_file(path, "model file", err);
    if (rc) return rc;
    return read_osim(NULL, 0, path, path, opt, d, notes, err);
}

int tlbf_model_read_osim_memory(const char *buf, size_t len, const char *source_name,
                                const tlbf_osim_options *opt, tlbf_model_desc *d, tlbf_notes *notes,
                                tlbf_error *err)
{
    return read_osim(buf, len, NULL, source_name, opt, d, notes, err);
}
