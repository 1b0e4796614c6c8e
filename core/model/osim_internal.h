/* osim_internal.h - private to the .osim reader (osim_reader.c, osim_xml.c,
 * osim_joints.c, osim_forces.c): the reading context and the helpers the
 * parts share. Not included from outside core/model. docs/opensim-import.md
 * says what is read and how. */
#ifndef TLBF_OSIM_INTERNAL_H
#define TLBF_OSIM_INTERNAL_H

#include "tlbf_model.h"

#include <libxml/tree.h>

#include <stddef.h>

/* Node marks in xmlNode._private: the element itself was used (look at its
 * children), or the element and everything below it were used. */
extern char osim_mark_used_node, osim_mark_used_tree;
#define USED_NODE ((void *)&osim_mark_used_node)
#define USED_TREE ((void *)&osim_mark_used_tree)

typedef struct note_kind {
    char *key;  /* what is aggregated: tag or "Class/property" */
    char *text; /* the note, without the count */
    int count;
} note_kind;

typedef struct osim_ctx {
    const char *src; /* file name used in messages, as the caller gave it */
    int strict;
    tlbf_model_desc *d;
    tlbf_error *err;
    xmlDocPtr doc;
    xmlNodePtr model;
    xmlNodePtr defaults;
    int version;
    /* element of each body (index = body index; [0] = Ground, may be NULL) */
    xmlNodePtr *body_elem;
    int cap_body_elem;
    /* v3: joint element of each body, found while reading bodies */
    xmlNodePtr *v3_joint;
    int cap_v3_joint;
    note_kind *notes;
    int n_notes, cap_notes;
    /* the joint being read: whether each of its coordinates gave motion_type */
    int motion_given[6];
} osim_ctx;

/* ---------------------------------------------- the document (osim_reader.c) */

/* Parse the file at path (or buf[0..len) when path is NULL) into c->doc, libxml2's own
 * messages silenced; errors name c->src and the line. */
int osim_read_doc(osim_ctx *c, const char *buf, size_t len, const char *path);
/* <OpenSimDocument Version> into c->version (0 when absent). */
int osim_read_version(osim_ctx *c, xmlNodePtr root);

/* ------------------------------------------------ errors and notes (osim_xml.c) */

/* Error "src:line: message" (line of `at`, when known); returns code. */
int osim_fail(osim_ctx *c, xmlNodePtr at, int code, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
int osim_oom(osim_ctx *c);

/* Record a note of kind `key` (aggregated: one note per kind, with a count).
 * Returns TLBF_OK or TLBF_ENOMEM (with the error set): no note is lost
 * silently. */
int osim_add_note(osim_ctx *c, const char *key, xmlNodePtr at, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
void osim_free_note_kinds(osim_ctx *c);

/* ------------------------------------------------------- XML (osim_xml.c) */

int osim_is_elem(xmlNodePtr n);
const char *osim_tag(xmlNodePtr n);
int osim_tag_is(xmlNodePtr n, const char *t);
xmlNodePtr osim_first_elem(xmlNodePtr e);
xmlNodePtr osim_next_elem(xmlNodePtr k);
xmlNodePtr osim_child(xmlNodePtr e, const char *name);
void osim_use(xmlNodePtr n);
void osim_use_tree(xmlNodePtr n);
xmlNodePtr osim_objects_of(xmlNodePtr set);
const char *osim_attr(xmlNodePtr e, const char *name);
char *osim_text_of(xmlNodePtr e);
void osim_name_of(xmlNodePtr e, char *buf, size_t size);
xmlNodePtr osim_prop(osim_ctx *c, xmlNodePtr e, const char *name);

/* Up to max decimal numbers from text: the count, -1 when a token is not a
 * decimal number (hex, inf, nan, trailing garbage) or there are more than
 * max; *bad (may be NULL) then points at the offending token. */
int osim_parse_numbers(const char *s, double *out, int max, const char **bad);
/* The numbers of property element p (of owner, for messages) into
 * v[0..max), their count in *n; errors name the property and the bad token. */
int osim_get_numbers_at(osim_ctx *c, xmlNodePtr owner, xmlNodePtr p, double *v, int max, int *n);
int osim_get_numbers(osim_ctx *c, xmlNodePtr e, const char *name, double *v, int n, int *found);
int osim_get_required(osim_ctx *c, xmlNodePtr e, const char *name, double *v, int n);
int osim_get_bool(osim_ctx *c, xmlNodePtr e, const char *name, int *v, int *found);
int osim_get_string(osim_ctx *c, xmlNodePtr e, const char *name, char *buf, size_t size,
                    int *found);

/* ---------------------------------------------- frames (osim_xml.c) */

int osim_is_identity_frame(const tlbf_frame_desc *f);
void osim_compose(const tlbf_frame_desc *outer, const tlbf_frame_desc *inner, tlbf_frame_desc *out);
void osim_frame_apply(const tlbf_frame_desc *f, const double p[3], double out[3]);
int osim_frame_of_path(osim_ctx *c, xmlNodePtr from, xmlNodePtr at, const char *path, int depth,
                       int *body, tlbf_frame_desc *f);

/* ------------------------------------------- functions (osim_xml.c) */

xmlNodePtr osim_function_elem(osim_ctx *c, xmlNodePtr e, const char *pname, int *err_rc);
int osim_parse_function(osim_ctx *c, xmlNodePtr fe, int n_args, tlbf_function *f, int depth);
int osim_get_function(osim_ctx *c, xmlNodePtr e, const char *pname, int n_args, tlbf_function *f,
                      int *found);
int osim_function_shift(tlbf_function *f, double t);

/* ------------------------------ bodies, joints, constraints (osim_joints.c) */

int osim_add_body(osim_ctx *c, xmlNodePtr e, const char *name, int v4);
int osim_read_ground(osim_ctx *c, xmlNodePtr g, int v4);
int osim_read_joint(osim_ctx *c, xmlNodePtr je, int child_body);
int osim_check_topology(osim_ctx *c);
int osim_read_constraints(osim_ctx *c);

/* --------------------------------------------- muscles (osim_forces.c) */

int osim_read_forces(osim_ctx *c);

#endif
