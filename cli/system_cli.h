/* system_cli.h - pieces shared by `tlbf info`, `check`, `simulate` and
 * `demo`: loading a model with its notes printed, and the summaries (text
 * and JSON) of a model and of a self-check. */
#ifndef TLBF_SYSTEM_CLI_H
#define TLBF_SYSTEM_CLI_H

#include <jansson.h>
#include <stdio.h>

#include "tlbf_dynamics.h"
#include "tlbf_model.h"

/* Read MODEL (.osim or native .json; `variant` may be NULL) with
 * tlbf_model_read, printing its notes as "tlbf: note: ..." (unless quiet).
 * Returns 0, or prints "tlbf: error: ..." and returns TLBF_EXIT_FAIL. */
int tlbf_cli_load_model(const char *path, const char *variant, int strict, int quiet,
                        tlbf_model_desc *d);
/* The same without printing the error: returns the TLBF_E* code and fills
 * err (its message names the file). Notes are printed unless quiet. */
int tlbf_cli_read_model(const char *path, const char *variant, int strict, int quiet,
                        tlbf_model_desc *d, tlbf_error *err);

/* Compile; on failure err holds the message (nothing printed). Prints the
 * compiler's notes unless quiet. */
int tlbf_cli_build_system(const tlbf_model_desc *d, int quiet, tlbf_system **sys, tlbf_error *err);

/* Model summary as JSON (sys may be NULL: counts then come from the
 * description, and build_error, if given, is reported). Caller decrefs. */
json_t *tlbf_cli_info_json(const tlbf_model_desc *d, const char *variant, const tlbf_system *sys,
                           const char *build_error);
/* The same summary as text. */
void tlbf_cli_info_text(FILE *out, const tlbf_model_desc *d, const char *variant,
                        const tlbf_system *sys, const char *build_error, int brief);

/* Print j indented on stdout with `real_precision` significant digits, then
 * json_decref it (j may be NULL: nothing printed). */
void tlbf_cli_put_json(json_t *j, int real_precision);

/* Self-check figures as JSON / text. */
json_t *tlbf_cli_check_json(const tlbf_model_desc *d, const tlbf_check_options *opt,
                            const tlbf_check_result *r);
void tlbf_cli_check_text(FILE *out, const tlbf_model_desc *d, const tlbf_check_options *opt,
                         const tlbf_check_result *r);

/* Parse the tolerance/sampling options shared by check and demo; returns 0
 * or TLBF_EXIT_USAGE (message printed). Any value may be NULL. */
int tlbf_cli_check_options(tlbf_check_options *opt, const char *seed, const char *samples,
                           const char *duration, const char *accuracy, const char *tol_kkt,
                           const char *tol_jacobian, const char *tol_energy,
                           const char *tol_constraint);

#endif
