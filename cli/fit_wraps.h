/* fit_wraps.h - `tlbf momentarms --fit-wraps FILE`: wrap objects fitted to
 * bone meshes (tlbf mesh fit --out) put in a model in place of its own, and
 * the moment arms of the two compared (docs/meshes.md, "Moment arms from
 * meshes"). */
#ifndef TLBF_CLI_FIT_WRAPS_H
#define TLBF_CLI_FIT_WRAPS_H

#include <jansson.h>

#include "momentarm_sweep.h"
#include "tlbf_model.h"

/* Put FILE's "wrap_objects" into d: an entry replaces the model's wrap
 * object of its "replaces" name, else of its own name (keeping the model's
 * name, so the muscles' path wraps use it), else it is added (and no path
 * uses it: a note says so). The model goes through the native JSON writer
 * and reader, so every entry is checked as a model file's would be; errors
 * name FILE and the entry. */
int tlbf_cli_apply_fit_wraps(tlbf_model_desc *d, const char *path, tlbf_error *err);

/* Per muscle: the largest and the root-mean-square difference of the
 * moment arms (fitted - model) and where the largest is. Caller decrefs. */
json_t *tlbf_cli_fit_difference_json(const tlbf_ma_result *model, const tlbf_ma_result *fitted);

/* base.svg / base.png: the moment arms with the model's wraps (solid) and
 * the fitted ones (dashed), and their difference, for the plotted muscles
 * (as tlbf_ma_plot picks them). */
int tlbf_cli_plot_fit_difference(const char *base, const tlbf_ma_result *model,
                                 const tlbf_ma_result *fitted, const char *muscles,
                                 tlbf_error *err);

#endif
