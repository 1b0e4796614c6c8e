/* posture_output.c - effort.csv, summary.json and the Fig. 11-style plot of
 * a posture sweep (tlbf_analysis.h, tlbf_posture_write; docs/prediction.md).
 * Written from the units in unit order with round-trip number formatting, so
 * a serial run, a threaded one, an MPI one and a resumed one write the same
 * bytes. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_analysis.h"

#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MIN_FIELDS 6

static void number_text(double v, char *buf, size_t size)
{
    if (isnan(v))
        snprintf(buf, size, "nan");
    else if (isinf(v))
        snprintf(buf, size, v > 0 ? "inf" : "-inf");
    else
        tlbf_format_double(v, buf, size);
}

static tlbf_posture_status status_of(double v)
{
    return isfinite(v) && v >= 0 && v < TLBF_POSTURE_N_STATUS ? (tlbf_posture_status)(int)v
                                                              : TLBF_POSTURE_QP_FAILED;
}

static int open_in(const char *dir, const char *name, char *path, size_t size, FILE **f,
                   tlbf_error *err)
{
    snprintf(path, size, "%s/%s", dir, name);
    *f = fopen(path, "w");
    return *f ? 0 : tlbf_error_set(err, TLBF_EIO, "%s: cannot write: %s", path, strerror(errno));
}

static int write_csv(const tlbf_posture_scenario *sc, const tlbf_sweep_result *res, const char *dir,
                     tlbf_error *err)
{
    char path[4096], a[40], b[40], c[40];
    FILE *f;
    int rc = open_in(dir, "effort.csv", path, sizeof path, &f, err);
    if (rc) return rc;
    fprintf(f, "target,load_kg,parameter,U,status\n");
    for (long u = 0; u < res->n_units; ++u) {
        const tlbf_sweep_unit *un = &res->units[u];
        int t = (int)(u / sc->n_loads), l = (int)(u % sc->n_loads);
        number_text(sc->loads[l], a, sizeof a);
        for (int k = 0; k < sc->samples; ++k) {
            const double *row = un->values && un->n > 3 * k + 2 ? un->values + 3 * k : NULL;
            number_text(row ? row[0] : NAN, b, sizeof b);
            number_text(row ? row[1] : NAN, c, sizeof c);
            fprintf(f, "%d,%s,%s,%s,%s\n", t, a, b, c,
                    tlbf_posture_status_name(status_of(row ? row[2] : NAN)));
        }
    }
    if (fclose(f) != 0) return tlbf_error_set(err, TLBF_EIO, "%s: cannot write", path);
    return 0;
}

/* JSON has no inf or nan: those become null. */
static json_t *jnum(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

static json_t *minimum_json(const tlbf_posture_scenario *sc, long u, const tlbf_sweep_unit *un)
{
    int t = (int)(u / sc->n_loads), l = (int)(u % sc->n_loads), n = tlbf_system_n(sc->sys);
    const double *m = un->values && un->n >= 3 * sc->samples + MIN_FIELDS + n
        ? un->values + 3 * sc->samples
        : NULL;
    json_t *o = json_object(), *q = json_array(), *pos = json_array();
    for (int k = 0; k < 3; ++k)
        json_array_append_new(pos, json_real(sc->targets[3 * t + k]));
    for (int i = 0; m && i < n; ++i)
        json_array_append_new(q, jnum(m[MIN_FIELDS + i]));
    json_object_set_new(o, "target", json_integer(t));
    json_object_set_new(o, "position", pos);
    json_object_set_new(o, "load_kg", json_real(sc->loads[l]));
    json_object_set_new(o, "parameter", jnum(m ? m[1] : NAN));
    json_object_set_new(o, "U", jnum(m ? m[2] : NAN));
    json_object_set_new(o, "q", q);
    json_object_set_new(o, "status",
                        json_string(tlbf_posture_status_name(status_of(m ? m[0] : NAN))));
    json_t *s = json_object();
    json_object_set_new(s, "parameter", jnum(m ? m[3] : NAN));
    json_object_set_new(s, "U", jnum(m ? m[4] : NAN));
    json_object_set_new(o, "sampled", s);
    json_object_set_new(o, "search_qps", jnum(m ? m[5] : NAN));
    if (un->code) json_object_set_new(o, "error", json_string(un->message ? un->message : ""));
    return o;
}

static int write_summary(const tlbf_posture_scenario *sc, const tlbf_sweep_result *res,
                         const char *dir, tlbf_error *err)
{
    json_t *root = json_object(), *minima = json_array(), *names = json_array();
    json_t *loads = json_array();
    int n = tlbf_system_n(sc->sys);
    for (int i = 0; i < n; ++i)
        json_array_append_new(names, json_string(tlbf_system_coordinate_name(sc->sys, i)));
    for (int l = 0; l < sc->n_loads; ++l)
        json_array_append_new(loads, json_real(sc->loads[l]));
    long failed = 0;
    for (long u = 0; u < res->n_units; ++u) {
        json_array_append_new(minima, minimum_json(sc, u, &res->units[u]));
        failed += res->units[u].code != 0;
    }
    json_object_set_new(root, "scenario", json_string(sc->name));
    json_object_set_new(root, "model", json_string(sc->model_path));
    json_object_set_new(root, "variant", sc->variant ? json_string(sc->variant) : json_null());
    json_object_set_new(root, "parameter", json_string(sc->param_label));
    json_object_set_new(root, "samples", json_integer(sc->samples));
    json_object_set_new(root, "loads_kg", loads);
    json_object_set_new(root, "targets", json_integer(sc->n_targets));
    json_object_set_new(root, "units", json_integer(res->n_units));
    json_object_set_new(root, "failed_units", json_integer(failed));
    json_object_set_new(root, "coordinates", names);
    json_object_set_new(root, "minima", minima);
    char path[4096];
    snprintf(path, sizeof path, "%s/summary.json", dir);
    int rc =
        json_dump_file(root, path, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(17));
    json_decref(root);
    return rc ? tlbf_error_set(err, TLBF_EIO, "%s: cannot write", path) : 0;
}

/* A small diamond around (x, y), to mark a minimum. */
static void diamond(double x, double y, double dx, double dy, double *px, double *py)
{
    const double ox[5] = {0, 1, 0, -1, 0}, oy[5] = {1, 0, -1, 0, 1};
    for (int k = 0; k < 5; ++k) {
        px[k] = x + dx * ox[k];
        py[k] = y + dy * oy[k];
    }
}

#define MAX_PANELS 4

static int write_plot(const tlbf_posture_scenario *sc, const tlbf_sweep_result *res,
                      const char *dir, tlbf_error *err)
{
    int panels = sc->n_targets < MAX_PANELS ? sc->n_targets : MAX_PANELS, L = sc->n_loads;
    int K = sc->samples;
    double *xs = calloc((size_t)panels * L * (K + 10), 2 * sizeof *xs);
    tlbf_plot_series *series = calloc((size_t)panels * L * 2, sizeof *series);
    tlbf_plot_panel *pan = calloc((size_t)panels, sizeof *pan);
    char(*labels)[48] = calloc((size_t)panels * L, sizeof *labels);
    char(*titles)[160] = calloc((size_t)panels, sizeof *titles);
    int rc = xs && series && pan && labels && titles
        ? 0
        : tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    double dx = (sc->param_hi - sc->param_lo) / 80;
    for (int t = 0; !rc && t < panels; ++t) {
        double ymax = 0;
        for (int l = 0; l < L; ++l) {
            const tlbf_sweep_unit *un = &res->units[(long)t * L + l];
            for (int k = 0; un->values && k < K; ++k)
                if (isfinite(un->values[3 * k + 1])) ymax = fmax(ymax, un->values[3 * k + 1]);
        }
        for (int l = 0; l < L; ++l) {
            const tlbf_sweep_unit *un = &res->units[(long)t * L + l];
            double *x = xs + 2 * (size_t)((t * L + l) * (K + 10)), *y = x + K + 10;
            int m = 0;
            for (int k = 0; un->values && k < K; ++k)
                if (isfinite(un->values[3 * k + 1])) {
                    x[m] = un->values[3 * k];
                    y[m++] = un->values[3 * k + 1];
                }
            tlbf_plot_series *s = &series[2 * (t * L + l)];
            snprintf(labels[t * L + l], 48, "%g kg", sc->loads[l]);
            *s = (tlbf_plot_series){x, y, m, labels[t * L + l], l % 9 + 1, 1};
            const double *mn = un->values ? un->values + 3 * K : NULL;
            int marked = mn && isfinite(mn[1]) && isfinite(mn[2]);
            if (marked) diamond(mn[1], mn[2], dx, ymax / 40 + 1e-12, x + K + 5, y + K + 5);
            s[1] = (tlbf_plot_series){x + K + 5, y + K + 5, marked ? 5 : 0, NULL, l % 9 + 1, 1};
        }
        snprintf(titles[t], 160, "target %d at (%.3g, %.3g, %.3g) m; minima marked", t,
                 sc->targets[3 * t], sc->targets[3 * t + 1], sc->targets[3 * t + 2]);
        pan[t] = (tlbf_plot_panel){titles[t], sc->param_label, "effort U = ||a||^2", 2 * L,
                                   &series[2 * t * L]};
    }
    char base[4096];
    snprintf(base, sizeof base, "%s/%s", dir, sc->name);
    if (!rc) rc = tlbf_plot_write(base, sc->figure_title, panels, pan, 0, 0, err);
    free(xs);
    free(series);
    free(pan);
    free(labels);
    free(titles);
    return rc;
}

int tlbf_posture_write(const tlbf_posture_scenario *sc, const tlbf_sweep_result *res,
                       const char *dir, int plot, tlbf_error *err)
{
    if (!res->units || res->n_units != tlbf_posture_units(sc))
        return tlbf_error_set(err, TLBF_EINVAL, "posture results: %ld units, the scenario has %ld",
                              res->n_units, tlbf_posture_units(sc));
    int rc = write_csv(sc, res, dir, err);
    if (!rc) rc = write_summary(sc, res, dir, err);
    if (!rc && plot) rc = write_plot(sc, res, dir, err);
    return rc;
}
