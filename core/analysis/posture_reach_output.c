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

/* ------------------------------------------------------------------ R1 */

static int r1_motion(const tlbf_posture_scenario *sc, const tlbf_reach_r1_result *r1,
                     const char *dir, tlbf_error *err)
{
    int n = r1->n;
    const char **labels = calloc((size_t)n, sizeof *labels);
    if (!labels) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    for (int i = 0; i < n; ++i)
        labels[i] = tlbf_system_coordinate_name(sc->sys, i);
    tlbf_table t;
    int rc = tlbf_table_init(&t, sc->name, n, labels, 0, err);
    for (int s = 0; !rc && s < r1->samples; ++s)
        rc = tlbf_table_append(&t, r1->t[s], r1->q + (size_t)n * s, err);
    char path[4200];
    snprintf(path, sizeof path, "%s/reach_r1.sto", dir);
    if (!rc) rc = tlbf_table_write(path, &t, err);
    tlbf_table_free(&t);
    free(labels);
    return rc;
}

static int r1_path(const tlbf_reach_r1_result *r1, const char *dir, tlbf_error *err)
{
    char path[4200], a[6][40];
    snprintf(path, sizeof path, "%s/reach_r1.csv", dir);
    FILE *f = fopen(path, "w");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot write: %s", path, strerror(errno));
    fprintf(f, "time,hand_x,hand_y,hand_z,U,U_s\n");
    for (int s = 0; s < r1->samples; ++s) {
        double v[6] = {
            r1->t[s], r1->hand[3 * s + 0], r1->hand[3 * s + 1], r1->hand[3 * s + 2], r1->U[s],
            r1->Us[s]};
        for (int c = 0; c < 6; ++c)
            tlbf_format_double(v[c], a[c], sizeof a[c]);
        fprintf(f, "%s,%s,%s,%s,%s,%s\n", a[0], a[1], a[2], a[3], a[4], a[5]);
    }
    return fclose(f) != 0 ? tlbf_error_set(err, TLBF_EIO, "%s: cannot write", path) : 0;
}

/* A JSON number, or null for NaN and infinities (which JSON lacks). */
static json_t *num(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

static json_t *posture_json(const double *q, int n)
{
    json_t *a = json_array();
    for (int i = 0; i < n; ++i)
        json_array_append_new(a, num(q[i]));
    return a;
}

static int r1_summary(const tlbf_posture_scenario *sc, const tlbf_reach_r1_result *r1,
                      const tlbf_reach_result *r3, double comparison, const char *dir,
                      tlbf_error *err)
{
    const tlbf_reach_r1_options *o = &sc->reach_r1;
    json_t *root = json_object(), *names = json_array(), *target = json_array();
    for (int i = 0; i < r1->n; ++i)
        json_array_append_new(names, json_string(tlbf_system_coordinate_name(sc->sys, i)));
    for (int k = 0; k < 3; ++k)
        json_array_append_new(target, num(sc->targets[k]));
    int last = r1->samples > 0 ? r1->samples - 1 : 0;
    json_object_set_new(root, "scenario", json_string(sc->name));
    json_object_set_new(root, "reconstruction",
                        json_string("R1: task-level control of the hand to x_f (law (40)) with "
                                    "null-space descent of a static effort U_s"));
    json_object_set_new(
        root, "effort",
        json_string(o->effort == TLBF_REACH_EFFORT_ACTIVATION ? "activation" : "lengths"));
    json_object_set_new(root, "kp", num(o->kp));
    json_object_set_new(root, "kv", num(o->kv));
    json_object_set_new(root, "k_U", num(o->k_U));
    json_object_set_new(root, "kv_posture", num(o->kv_posture));
    json_object_set_new(root, "duration", num(o->duration));
    json_object_set_new(root, "t_end", num(r1->samples > 0 ? r1->t[last] : 0.0));
    json_object_set_new(root, "complete",
                        json_boolean(r1->samples > 0 && r1->t[last] >= o->duration - 1e-12));
    json_object_set_new(root, "samples", json_integer(r1->samples));
    json_object_set_new(root, "target", target);
    json_object_set_new(root, "action", num(r1->action));
    json_object_set_new(root, "target_error", num(r1->target_error));
    json_object_set_new(root, "final_speed", num(r1->final_speed));
    json_object_set_new(root, "null_gradient", num(r1->null_gradient));
    json_object_set_new(root, "U_s_initial", num(r1->samples > 0 ? r1->Us[0] : NAN));
    json_object_set_new(root, "U_s_final", num(r1->samples > 0 ? r1->Us[last] : NAN));
    int out = r1->first_out_of_range;
    json_object_set_new(
        root, "first_out_of_range",
        out >= 0 ? json_pack("{s:f, s:s}", "t", r1->t[out], "coordinate",
                             tlbf_system_coordinate_name(sc->sys, r1->out_of_range_coordinate))
                 : json_null());
    json_object_set_new(root, "steps", json_integer(r1->steps));
    json_object_set_new(root, "evaluations", json_integer(r1->evaluations));
    json_object_set_new(root, "cpu_seconds", num(r1->cpu_seconds));
    json_object_set_new(root, "coordinates", names);
    json_object_set_new(root, "q_initial", posture_json(r1->q, r1->samples > 0 ? r1->n : 0));
    json_object_set_new(root, "q_final",
                        posture_json(r1->q + (size_t)r1->n * last, r1->samples > 0 ? r1->n : 0));
    if (r3) {
        json_t *c = json_object();
        json_object_set_new(c, "R3_action", num(r3->action));
        json_object_set_new(c, "R1_action_on_R3_knots", num(comparison));
        json_object_set_new(c, "knots", json_integer(r3->knots));
        json_object_set_new(root, "comparison", c);
    }
    char path[4200];
    snprintf(path, sizeof path, "%s/reach_r1_summary.json", dir);
    int rc =
        json_dump_file(root, path, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(17));
    json_decref(root);
    return rc ? tlbf_error_set(err, TLBF_EIO, "%s: cannot write", path) : 0;
}

/* One figure with R1 (and R3 when given): initial configuration dashed, the
 * final ones solid, both hand paths; U(t) of each below. */
static int r1_figure(const tlbf_posture_scenario *sc, tlbf_state *st,
                     const tlbf_reach_r1_result *r1, const tlbf_reach_result *r3, const char *dir,
                     tlbf_error *err)
{
    int m = sc->n_figure_points, S = r1->samples, N = r3 ? r3->knots : 0;
    double sx[3][16], sy[3][16];
    size_t len = 3 * (size_t)S + 3 * (size_t)(N + 1) + 1;
    double *px = malloc(len * sizeof *px), *py = px + S, *ax = py + S;
    double *rx = ax + S, *ry = rx + N + 1, *rt = ry + N + 1;
    if (!px) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    int rc = stick(sc, st, r1->q, sx[0], sy[0], err);
    if (!rc) rc = stick(sc, st, r1->q + (size_t)r1->n * (S - 1), sx[1], sy[1], err);
    if (!rc && r3) rc = stick(sc, st, r3->q + (size_t)r3->n * N, sx[2], sy[2], err);
    for (int s = 0; s < S; ++s) {
        px[s] = r1->hand[3 * s + sc->figure_plane[0]];
        py[s] = r1->hand[3 * s + sc->figure_plane[1]];
    }
    for (int k = 0; !rc && r3 && k <= N; ++k) {
        double p[3];
        rc = tlbf_state_set_q(sc->sys, st, r3->q + (size_t)r3->n * k, err);
        if (!rc)
            rc =
                tlbf_station_position(sc->sys, st, sc->opt.hand_body, sc->opt.hand_station, p, err);
        rx[k] = p[sc->figure_plane[0]];
        ry[k] = p[sc->figure_plane[1]];
        if (k < N) rt[k] = sc->reach.duration * (k + 1) / N;
    }
    char xl[32], yl[32], base[4200];
    snprintf(xl, sizeof xl, "%c (m, ground)", 'x' + sc->figure_plane[0]);
    snprintf(yl, sizeof yl, "%c (m, ground)", 'x' + sc->figure_plane[1]);
    tlbf_plot_series conf[5] = {{sx[0], sy[0], m, "q(t_o)", 1, 2},
                                {sx[1], sy[1], m, "q(t_f), R1", 2, 1},
                                {px, py, S, "hand path, R1", 2, 3},
                                {sx[2], sy[2], m, "q(t_f), R3", 3, 1},
                                {rx, ry, N + 1, "hand path, R3", 3, 3}};
    tlbf_plot_series eff[2] = {{r1->t, r1->U, S, "U(t), R1", 2, 1},
                               {rt, r3 ? r3->U : NULL, N, "U(t), R3 (per interval)", 3, 2}};
    tlbf_plot_panel panels[2] = {
        {"initial and final configurations", xl, yl, r3 ? 5 : 3, conf},
        {"effort along the movement, criterion (91)", "time (s)", "U", r3 ? 2 : 1, eff}};
    snprintf(base, sizeof base, "%s/%s", dir, sc->name);
    if (!rc) rc = tlbf_plot_write(base, sc->figure_title, 2, panels, 0, 0, err);
    free(px);
    return rc;
}

int tlbf_reach_r1_write(const tlbf_posture_scenario *sc, const tlbf_reach_r1_result *r1,
                        const tlbf_reach_result *r3, double comparison_action, const char *dir,
                        int plot, tlbf_error *err)
{
    tlbf_state *st = NULL;
    int rc = r1_motion(sc, r1, dir, err);
    if (!rc) rc = r1_path(r1, dir, err);
    if (!rc) rc = r1_summary(sc, r1, r3, comparison_action, dir, err);
    if (!rc && plot && sc->n_figure_points >= 2 && r1->samples >= 2) {
        rc = tlbf_state_create(sc->sys, &st, err);
        if (!rc) rc = r1_figure(sc, st, r1, r3, dir, err);
    }
    tlbf_state_free(st);
    return rc;
}
