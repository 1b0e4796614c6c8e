/* json_reader_internal.h - what the JSON-file readers of core/analysis (posture
 * scenarios, studies) share: errors as "file:line: message", the line found
 * from the key's first occurrence, unknown keys, bounded numbers. Private to
 * core/analysis. */
#ifndef TLBF_JSON_READER_INTERNAL_H
#define TLBF_JSON_READER_INTERNAL_H

#include "tlbf_model.h"

#include <jansson.h>

typedef struct json_reader {
    const char *src;             /* the path as given */
    char *text;                  /* the file's bytes */
    const tlbf_model_desc *desc; /* the model the file names, once read (may stay NULL) */
    tlbf_error *err;
    const char *from; /* where line lookups start (NULL: the start) */
} json_reader;

/* Line of the first "key" (with its quotes) at or after r->from; 0 when absent. */
int json_reader_line(const json_reader *r, const char *key);

/* TLBF_EINVAL with "src:line: message" (the line of key, when found). */
int json_reader_fail(json_reader *r, const char *key, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Every key of obj is one of allowed (NULL-terminated), else "what: unknown key". */
int json_reader_check_keys(json_reader *r, json_t *obj, const char *what,
                           const char *const *allowed);

/* A finite number of magnitude at most limit. */
int json_reader_number(json_reader *r, json_t *v, const char *key, const char *what, double limit,
                       double *out);

#endif
