/* check_report.h - self-check figures and options shared by `tlbf check`
 * and `tlbf demo`. */
#ifndef TLBF_CHECK_REPORT_H
#define TLBF_CHECK_REPORT_H

#include <jansson.h>
#include <stdio.h>

#include "tlbf_dynamics.h"
#include "tlbf_model.h"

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
