/* tlbf_io.h - the file and figure writers and readers every tool shares:
 * OpenSim storage files (.sto/.mot) and line plots (SVG + PNG). */
#ifndef TLBF_IO_H
#define TLBF_IO_H

#include <stdio.h>
#include "tlbf_base.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ================================================================== */
/* storage files (.sto, .mot) */
/* ================================================================== */

/* OpenSim storage files (.sto, .mot): read both header
 * generations (version=1 with endheader; the older "name / nRows= /
 * nColumns=" form), write OpenSim 4's layout. Time is always the first
 * column. Angles stay as the file has them: in_degrees says which. */

typedef struct tlbf_table {
    char *name;     /* first header line */
    int in_degrees; /* header inDegrees=yes */
    int n_rows;
    int n_cols;    /* data columns, time excluded */
    char **labels; /* n_cols labels (time's label not included) */
    double *time;  /* n_rows */
    double *data;  /* row-major: data[r * n_cols + c] */
    int capacity;  /* rows allocated */
    int *line;     /* n_rows: the file line of each row (tlbf_table_read), or NULL */
    int version;   /* the header's version= (tlbf_table_read); 0 when absent, as OpenSim */
    char *unit_note; /* why the angle unit was assumed, when the header did not say
                        (tlbf_table_read; NULL otherwise): callers show it as a note */
} tlbf_table;

int tlbf_table_init(tlbf_table *t, const char *name, int n_cols, const char *const *labels,
                    int in_degrees, tlbf_error *err);
int tlbf_table_append(tlbf_table *t, double time, const double *row, tlbf_error *err);
void tlbf_table_free(tlbf_table *t);
int tlbf_table_find(const tlbf_table *t, const char *label); /* -1 if absent */
/* Column of coordinate `name`: the exact label, or an OpenSim 4 state label
 * ".../<name>/value"; -1 if absent. */
int tlbf_table_find_coordinate(const tlbf_table *t, const char *name);

/* Read; errors name the file as given and the line (bad numbers, short
 * rows, missing endheader, non-monotonic time, a directory). Numbers must be
 * decimal: hex, inf and nan are rejected with the column's label.
 * Angle units follow OpenSim's Storage: a file whose header has no
 * version= of 1 or more is a SIMM-era file, and a SIMM-era `.mot` is in
 * degrees whatever its inDegrees says ("Motion files from SIMM are in
 * degrees"); any other file without inDegrees is in radians. Whenever the
 * unit was not stated by a versioned header, unit_note says which unit was
 * assumed and why. */
int tlbf_table_read(const char *path, tlbf_table *t, tlbf_error *err);
int tlbf_table_write(const char *path, const tlbf_table *t, tlbf_error *err);

/* Streaming writer for simulations: rows reach the file as they come, so a
 * run that stops early keeps what it wrote. */
typedef struct tlbf_sto_writer {
    FILE *f;
    int n_cols;
    long rows;
    long nrows_offset; /* where the nRows field sits, patched at close */
    char *path;
} tlbf_sto_writer;

int tlbf_sto_writer_open(tlbf_sto_writer *w, const char *path, const char *name, int n_cols,
                         const char *const *labels, int in_degrees, tlbf_error *err);
int tlbf_sto_writer_row(tlbf_sto_writer *w, double time, const double *row, tlbf_error *err);
int tlbf_sto_writer_close(tlbf_sto_writer *w, tlbf_error *err);

/* ================================================================== */
/* plots */
/* ================================================================== */

/* line plots through PLplot: stacked panels of x-y series
 * with a legend, written as SVG (svg device) and PNG (pngcairo device).
 * PLplot keeps global state: call from one thread at a time. */

typedef struct tlbf_plot_series {
    const double *x, *y;
    int n;
    const char *label; /* legend text (NULL: no legend entry) */
    int color;         /* 0..9 in tlbf's palette (black, blue, red, green, orange, ...) */
    int style;         /* 1 solid, 2 dashed, 3 dotted, 4 dash-dot (PLplot line styles 1..8) */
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
