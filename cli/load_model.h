/* load_model.h - model loading shared by `tlbf info`, `check`, `simulate`,
 * `invdyn` and `demo` (docs/architecture.md, "cli/"). */
#ifndef TLBF_LOAD_MODEL_H
#define TLBF_LOAD_MODEL_H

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

#endif
