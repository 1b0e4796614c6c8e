/* posture_reach_output.c - what `tlbf reach` writes (tlbf_analysis.h,
 * tlbf_reach_write; docs/prediction.md): q(t) as an OpenSim storage file, the
 * hand path and U(t) as CSV, the action in a summary, and the Fig. 13-style
 * figure (the initial and final configurations as stick figures in the
 * scenario's plane, the hand path between them, and U(t)). */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_analysis.h"

#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int write_motion(const tlbf_posture_scenario *sc, const tlbf_reach_result *res,
                        const char *dir, tlbf_error *err)
{
    int n = res->n, N = res->knots;
    const char **labels = calloc((size_t)n, sizeof *labels);
    if (!labels) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    for (int i = 0; i < n; ++i)
        labels[i] = tlbf_system_coordinate_name(sc->sys, i);
    tlbf_table t;
    int rc = tlbf_table_init(&t, sc->name, n, labels, 0, err);
    for (int k = 0; !rc && k <= N; ++k)
        rc = tlbf_table_append(&t, sc->reach.duration * k / N, res->q + (size_t)n * k, err);
    char path[4200];
    snprintf(path, sizeof path, "%s/reach.sto", dir);
    if (!rc) rc = tlbf_table_write(path, &t, err);
    tlbf_table_free(&t);
    free(labels);
    return rc;
}

/* Hand path and U(t): t, hand_x, hand_y, hand_z, U (U of the interval that
 * ends at the knot; empty at t = 0). hand (3 (N + 1)) is filled. */
static int write_path(const tlbf_posture_scenario *sc, tlbf_state *st, const tlbf_reach_result *res,
                      const char *dir, double *hand, tlbf_error *err)
{
    char path[4200], a[4][40];
    snprintf(path, sizeof path, "%s/reach.csv", dir);
    FILE *f = fopen(path, "w");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot write: %s", path, strerror(errno));
    fprintf(f, "time,hand_x,hand_y,hand_z,U\n");
    int rc = 0;
    for (int k = 0; !rc && k <= res->knots; ++k) {
        double *x = hand + 3 * k;
        rc = tlbf_state_set_q(sc->sys, st, res->q + (size_t)res->n * k, err);
        if (!rc)
            rc =
                tlbf_station_position(sc->sys, st, sc->opt.hand_body, sc->opt.hand_station, x, err);
        tlbf_format_double(sc->reach.duration * k / res->knots, a[0], sizeof a[0]);
        for (int c = 0; c < 3; ++c)
            tlbf_format_double(x[c], a[c + 1], sizeof a[c + 1]);
        char u[40] = "";
        if (k > 0) tlbf_format_double(res->U[k - 1], u, sizeof u);
        if (!rc) fprintf(f, "%s,%s,%s,%s,%s\n", a[0], a[1], a[2], a[3], u);
    }
    if (fclose(f) != 0 && !rc) rc = tlbf_error_set(err, TLBF_EIO, "%s: cannot write", path);
    return rc;
}

static int write_summary(const tlbf_posture_scenario *sc, const tlbf_reach_result *res,
                         const char *dir, tlbf_error *err)
{
    json_t *root = json_object(), *q0 = json_array(), *qf = json_array(), *names = json_array();
    for (int i = 0; i < res->n; ++i) {
        json_array_append_new(names, json_string(tlbf_system_coordinate_name(sc->sys, i)));
        json_array_append_new(q0, json_real(res->q[i]));
        json_array_append_new(qf, json_real(res->q[(size_t)res->n * res->knots + i]));
    }
    json_t *target = json_array();
    for (int k = 0; k < 3; ++k)
        json_array_append_new(target, json_real(sc->targets[k]));
    json_object_set_new(root, "scenario", json_string(sc->name));
    json_object_set_new(root, "reconstruction",
                        json_string("R3: direct minimization of the "
                                    "discretized action (90) with (91)"));
    json_object_set_new(root, "knots", json_integer(res->knots));
    json_object_set_new(root, "duration", json_real(sc->reach.duration));
    json_object_set_new(root, "target", target);
    json_object_set_new(root, "action", json_real(res->action));
    json_object_set_new(root, "target_error", json_real(res->target_error));
    json_object_set_new(root, "bfgs_iterations", json_integer(res->iterations));
    json_object_set_new(root, "rounds", json_integer(res->rounds));
    json_object_set_new(root, "coordinates", names);
    json_object_set_new(root, "q_initial", q0);
    json_object_set_new(root, "q_final", qf);
    char path[4200];
    snprintf(path, sizeof path, "%s/reach_summary.json", dir);
    int rc =
        json_dump_file(root, path, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(17));
    json_decref(root);
    return rc ? tlbf_error_set(err, TLBF_EIO, "%s: cannot write", path) : 0;
}

/* The stick figure of knot k (the scenario's points, in its plane). */
static int stick(const tlbf_posture_scenario *sc, tlbf_state *st, const double *q, double *x,
                 double *y, tlbf_error *err)
{
    int rc = tlbf_state_set_q(sc->sys, st, q, err);
    for (int i = 0; !rc && i < sc->n_figure_points; ++i) {
        double p[3];
        rc = tlbf_station_position(sc->sys, st, sc->figure_bodies[i], sc->figure_stations[i], p,
                                   err);
        x[i] = p[sc->figure_plane[0]];
        y[i] = p[sc->figure_plane[1]];
    }
    return rc;
}

static int write_figure(const tlbf_posture_scenario *sc, tlbf_state *st,
                        const tlbf_reach_result *res, const double *hand, const char *dir,
                        tlbf_error *err)
{
    int N = res->knots, m = sc->n_figure_points;
    double sx[2][16], sy[2][16];
    double *px = malloc((size_t)(N + 1) * 4 * sizeof *px), *py = px + N + 1;
    double *t = py + N + 1, *u = t + N + 1;
    if (!px) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    int rc = stick(sc, st, res->q, sx[0], sy[0], err);
    if (!rc) rc = stick(sc, st, res->q + (size_t)res->n * N, sx[1], sy[1], err);
    for (int k = 0; k <= N; ++k) {
        px[k] = hand[3 * k + sc->figure_plane[0]];
        py[k] = hand[3 * k + sc->figure_plane[1]];
        if (k < N) t[k] = sc->reach.duration * (k + 1) / N, u[k] = res->U[k];
    }
    char xl[32], yl[32], title[160];
    snprintf(xl, sizeof xl, "%c (m, ground)", 'x' + sc->figure_plane[0]);
    snprintf(yl, sizeof yl, "%c (m, ground)", 'x' + sc->figure_plane[1]);
    tlbf_plot_series conf[3] = {{sx[0], sy[0], m, "q(t_o)", 1, 2},
                                {sx[1], sy[1], m, "q(t_f)", 2, 1},
                                {px, py, N + 1, "hand path", 3, 3}};
    tlbf_plot_series eff = {t, u, N, "U(t), criterion (91)", 1, 1};
    tlbf_plot_panel panels[2] = {{"initial and final configurations", xl, yl, 3, conf},
                                 {"effort along the movement", "time (s)", "U", 1, &eff}};
    snprintf(title, sizeof title, "%s", sc->figure_title);
    char base[4200];
    snprintf(base, sizeof base, "%s/%s", dir, sc->name);
    if (!rc) rc = tlbf_plot_write(base, title, 2, panels, 0, 0, err);
    free(px);
    return rc;
}

int tlbf_reach_write(const tlbf_posture_scenario *sc, const tlbf_reach_result *res, const char *dir,
                     int plot, tlbf_error *err)
{
    tlbf_state *st = NULL;
    double *hand = malloc(3 * (size_t)(res->knots + 1) * sizeof *hand);
    int rc = hand ? tlbf_state_create(sc->sys, &st, err)
                  : tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    if (!rc) rc = write_motion(sc, res, dir, err);
    if (!rc) rc = write_path(sc, st, res, dir, hand, err);
    if (!rc) rc = write_summary(sc, res, dir, err);
    if (!rc && plot && sc->n_figure_points >= 2) rc = write_figure(sc, st, res, hand, dir, err);
    tlbf_state_free(st);
    free(hand);
    return rc;
}
