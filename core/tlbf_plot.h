/* tlbf_plot.h - line plots through PLplot: stacked panels of x-y series
 * with a legend, written as SVG (svg device) and PNG (pngcairo device).
 * PLplot keeps global state: call from one thread at a time. */
#ifndef TLBF_PLOT_H
#define TLBF_PLOT_H

#include "tlbf_base.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct tlbf_plot_series {
    const double *x, *y;
    int n;
    const char *label;  /* legend text (NULL: no legend entry) */
    int color;          /* 0..9 in tlbf's palette (black, blue, red, green, orange, ...) */
    int style;          /* 1 solid, 2 dashed, 3 dotted, 4 dash-dot (PLplot line styles 1..8) */
} tlbf_plot_series;

typedef struct tlbf_plot_panel {
    const char *title, *xlabel, *ylabel;
    int n_series;
    const tlbf_plot_series *series;
} tlbf_plot_panel;

/* Write base.svg and base.png (panels stacked top to bottom; width x height
 * pixels, 0 for 900 x 420 per panel). */
int tlbf_plot_write(const char *base, const char *title, int n_panels,
                    const tlbf_plot_panel *panels, int width, int height, tlbf_error *err);

#ifdef __cplusplus
}
#endif
#endif
