/* demo_views.h - the pictures step of `tlbf demo` (docs/views.md). */
#ifndef TLBF_DEMO_VIEWS_H
#define TLBF_DEMO_VIEWS_H

#include <jansson.h>

/* Fig. 8 (constrained and simple shoulder paths at one pose) and a strip of
 * frames of the Fig. 7 motion into OUT/fig8/; fills entry (step, status,
 * message). Returns 0 passed, -1 failed (printed), 2 not run (no out_dir,
 * or a source tree without the shoulder). */
int tlbf_demo_views(const char *source_dir, const char *data_dir, const char *out_dir,
                    json_t *entry);

#endif
