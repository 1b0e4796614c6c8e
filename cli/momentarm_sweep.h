/* momentarm_sweep.h - a sweep of one coordinate with every selected muscle's
 * length, moment arm (along the constraint manifold), isometric force at full
 * activation, capacity and wrap contacts at each sample; its CSV, JSON
 * summary and Fig. 9 plot. Shared by `tlbf momentarms` and `tlbf demo`
 * (docs/cli.md, "tlbf momentarms"). */
#ifndef TLBF_MOMENTARM_SWEEP_H
#define TLBF_MOMENTARM_SWEEP_H

#include <jansson.h>

#include "tlbf_dynamics.h"

typedef struct tlbf_ma_options {
    const char *coordinate; /* swept coordinate (an independent, rotational one) */
    double from_deg, to_deg;
    int steps;           /* intervals: steps + 1 samples, both ends included */
    const char *muscles; /* comma-separated names; NULL or "" = every muscle */
    tlbf_path_engine engine;
    int n_set; /* coordinates held at a value: degrees (rotational) or metres */
    const char *const *set_names;
    const double *set_values;
} tlbf_ma_options;

typedef struct tlbf_ma_result {
    char *variant; /* label of the run ("" when none) */
    char *coordinate;
    int n_samples;
    int r;                  /* selected muscles */
    char **names;           /* r */
    double *q;              /* n_samples, rad */
    double *length;         /* [k * r + i], m */
    double *moment_arm;     /* [k * r + i], m, about the swept coordinate */
    double *iso_force;      /* [k * r + i], N, a = 1, rigid tendon, zero velocity; NaN where the
                          * muscle cannot take the length (fibre not positive) */
    double *capacity;       /* [k * r + i], N m: moment_arm * iso_force */
    int *wrap_offset;       /* r + 1: muscle i's wraps are wrap_offset[i] .. [i+1]-1 */
    char **wrap_names;      /* the active wraps' objects, wrap_offset[r] of them */
    unsigned char *contact; /* [k * wrap_offset[r] + w] */
    int n_jumps;            /* moment-arm jumps in all (jumps holds at most max_jumps) */
    int n_defects;          /* of which no contact changed there */
    int n_stored;
    tlbf_moment_arm_jump *jumps;
    tlbf_moment_arm_jump *length_jumps; /* the same rule on the lengths */
    int n_length_jumps, n_length_stored;
    int n_force_failures;     /* samples x muscles whose force could not be evaluated (NaN) */
    char force_message[1200]; /* the first of them */
} tlbf_ma_result;

/* Compile only what the sweep asks for: move the muscles named in the
 * comma-separated `muscles` to the front of d->muscles (description order)
 * and set d->n_muscles to their count, so that a muscle not asked for (and
 * a wrap an engine cannot do on it) stays out of the system built from d.
 * Returns the previous count: restore d->n_muscles to it before freeing d.
 * NULL or "" keeps every muscle. */
int tlbf_ma_keep_muscles(tlbf_model_desc *d, const char *muscles);

/* Check the options against the system (coordinate exists, is unlocked,
 * rotational and independent; --set names are unlocked independents;
 * muscles exist; steps >= 1). TLBF_EINVAL with a message naming the culprit
 * (and, for a dependent, its coupling). */
int tlbf_ma_check_options(const tlbf_system *sys, const tlbf_ma_options *opt, tlbf_error *err);

/* Run the sweep on `sys` (options as checked above); fills res (free it
 * with tlbf_ma_result_free, also after a failure). */
int tlbf_ma_sweep(const tlbf_system *sys, const tlbf_ma_options *opt, const char *variant,
                  tlbf_ma_result *res, tlbf_error *err);
void tlbf_ma_result_free(tlbf_ma_result *res);

/* The CSV: <coordinate>_deg, <coordinate>_rad, then per muscle NAME_length,
 * NAME_moment_arm, NAME_isometric_force, NAME_capacity, then one
 * NAME_contact_<WRAP> column (0/1) per muscle wrap. */
int tlbf_ma_write_csv(const char *path, const tlbf_ma_result *res, tlbf_error *err);

/* The run's summary: samples, ranges, jumps (step, angle, muscle, before,
 * after, contact_changed). Caller decrefs. */
json_t *tlbf_ma_summary_json(const tlbf_ma_result *res);

/* Fig. 9: moment arms, isometric forces and capacities against the swept
 * coordinate (degrees), one colour per muscle, one line style per run
 * (solid, dashed, ...). Plotted: DELT1-3 when `muscles` (the user's
 * selection) is NULL or empty and the model has them, else the first ten
 * muscles of the first run. Writes base.svg and base.png. */
int tlbf_ma_plot(const char *base, const char *title, int n_runs, const tlbf_ma_result *runs,
                 const char *muscles, tlbf_error *err);

#endif
