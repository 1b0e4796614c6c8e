/* model_json_common.h - private to the native JSON format's files
 * (model_json_read.c: values and elements; model_json_file.c: variants,
 * files and the dispatch by extension; model_json_write.c: the writer).
 * Not included from outside core/model. The format: docs/model-format.md. */
#ifndef TLBF_MODEL_JSON_COMMON_H
#define TLBF_MODEL_JSON_COMMON_H

#include "tlbf_model.h"

#include <jansson.h>

#include <stddef.h>

/* Native names of the description's enumerations, indexed by value. */
extern const char *const mj_motion_names[3]; /* tlbf_motion_type */
extern const char *const mj_wrap_names[4];   /* tlbf_wrap_type */
extern const char *const mj_point_names[3];  /* tlbf_path_point_type */
/* "constant", "linear", ...; NULL for an unknown type. */
const char *mj_fn_type_name(tlbf_function_type t);

/* The reading context. */
typedef struct rd {
    const char *source; /* file name for messages */
    char prefix[160];   /* "variant 'x': " or "" */
    tlbf_model_desc *d;
    tlbf_error *err;
    signed char *coord_has_range;  /* per coordinate: range given */
    signed char *coord_has_motion; /* per coordinate: motion given */
} rd;

/* Error "<source>: <prefix><message>"; returns code. */
int mj_rfail(rd *r, int code, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
/* Describe a wrong value for messages (strings are quoted). */
void mj_describe(const json_t *v, char *buf, size_t size);
/* Unknown keys are errors (typos); keys starting with '_' are comments. */
int mj_check_keys(rd *r, const json_t *obj, const char *const *allowed, const char *path);
int mj_need_object(rd *r, const json_t *v, const char *path);
int mj_get_str(rd *r, const json_t *obj, const char *key, const char **out, int required,
               const char *def, const char *path);
int mj_get_vec(rd *r, const json_t *obj, const char *key, double *out, size_t n, int required,
               const double *def, const char *path);

/* The element arrays of a model object, in dependency order. */
int mj_read_bodies(rd *r, const json_t *root);
int mj_read_coordinates(rd *r, const json_t *root);
int mj_read_joints(rd *r, const json_t *root);
int mj_read_couplings(rd *r, const json_t *root);
int mj_read_wrap_objects(rd *r, const json_t *root);
int mj_read_muscles(rd *r, const json_t *root);
int mj_read_meshes(rd *r, const json_t *root);

#endif
