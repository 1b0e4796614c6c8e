/* model_report.h - the model summary of `tlbf info` and `tlbf demo`, and
 * the JSON printer of info and check. */
#ifndef TLBF_MODEL_REPORT_H
#define TLBF_MODEL_REPORT_H

#include <jansson.h>
#include <stdio.h>

#include "tlbf_dynamics.h"
#include "tlbf_model.h"

/* Model summary as JSON (sys may be NULL: counts then come from the
 * description, and build_error, if given, is reported). Caller decrefs. */
json_t *tlbf_cli_info_json(const tlbf_model_desc *d, const char *variant, const tlbf_system *sys,
                           const char *build_error);
/* The same summary as text. */
void tlbf_cli_info_text(FILE *out, const tlbf_model_desc *d, const char *variant,
                        const tlbf_system *sys, const char *build_error, int brief);

/* Each muscle: class, parameters, curves source, path points (type, body)
 * and wraps (object, type, method, range); the "muscle_details" of the
 * summary's JSON, and the listing of its text form (not brief). */
json_t *tlbf_cli_muscles_json(const tlbf_model_desc *d);
void tlbf_cli_muscles_text(FILE *out, const tlbf_model_desc *d);

/* Print j indented on stdout with `real_precision` significant digits, then
 * json_decref it (j may be NULL: nothing printed). */
void tlbf_cli_put_json(json_t *j, int real_precision);

#endif
