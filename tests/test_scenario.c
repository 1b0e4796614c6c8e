/* test_scenario.c - closed-loop task control on the shipped shoulder
 * (models/shoulder_desapio13.json) through the scenario driver:
 *  - Fig. 7 (models/scenarios/fig7.json): every task coordinate follows the
 *    critically damped closed form e(t) = (e0 + (e0' + w e0) t) exp(-w t),
 *    w = 10, within 1e-6 rad over the whole run (checked again here from the
 *    written .sto files against a closed form computed in this file); S_p tau
 *    = 0 to rounding at every control evaluation and in the written torques;
 *    the constraints hold to 1e-9 (the driver's phi and, independently, the
 *    chapter's eq. (37) slopes applied to the written coordinates);
 *  - the constrained and simple variants need different tau6, tau7 for the
 *    identical task motion, and what MATH 5.3 says about tau9 (see
 *    test_fig7_torques for exactly what is asserted);
 *  - a station task on the hand and a frame-orientation task on the humerus
 *    reach their goals with the same closed form (3-D); this and every other
 *    closed-form check below is recomputed here from the written task file
 *    (closed_form_deviation_from_file), not read from the driver's summary;
 *  - zero-order-hold control at a fixed rate converges to the continuous law;
 *  - bad scenarios fail before anything is simulated, and a diverging run
 *    stops with a message and keeps its results. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"

#include "tlbf_control.h"
#include "tlbf_io.h"
#include "tlbf_dynamics.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static char model_path[4096], fig7_path[4096], models_dir[4096];

static int setup(void **state)
{
    (void)state;
    snprintf(model_path, sizeof model_path, "%s",
             tlbf_test_source("models/shoulder_desapio13.json"));
    snprintf(fig7_path, sizeof fig7_path, "%s", tlbf_test_source("models/scenarios/fig7.json"));
    snprintf(models_dir, sizeof models_dir, "%s", tlbf_test_source("models/scenarios"));
    return 0;
}

static int exists(const char *dir, const char *file)
{
    char p[8400];
    snprintf(p, sizeof p, "%s/%s", dir, file);
    struct stat sb;
    return stat(p, &sb) == 0 && sb.st_size > 0;
}

static const char *outdir(const char *name)
{
    static char p[4200];
    snprintf(p, sizeof p, "%s/%s", tlbf_test_tmpdir(), name);
    return p;
}

/* independent closed form of e'' + 20 e' + 100 e = 0 */
static double crit(double e0, double e0dot, double w, double t)
{
    return (e0 + (e0dot + w * e0) * t) * exp(-w * t);
}

/* ------------------------------------------------------------------
 * The closed form, recomputed here from the written V_task.sto alone. A
 * task in these tests starts at rest with kp = 100, kv = 20 (w = 10):
 *  - step goal: e(t) = e0 (1 + w t) exp(-w t), e0 = goal - x(0);
 *  - min-jerk over T: e = 0 about x_d = x(0) + s(t) (goal - x(0)),
 *    s = 10 a^3 - 15 a^4 + 6 a^5, a = min(t / T, 1) (docs/control.md);
 *  - orientation (rows <name>_rx, _ry, _rz: X-Y-Z body-fixed angles): the
 *    error is the rotation vector of R_d R^T with R_d = exp(s theta) R(0),
 *    theta the goal offset, and a step follows e(t) = theta (1 + w t) exp(-w t)
 *    (rotation about a fixed axis). Rotation helpers written here, not
 *    taken from the library. */
typedef struct task_check {
    const char *name; /* a coordinate row, or the task name of station / orientation rows */
    char kind;        /* 'c' one coordinate row, 's' station (_x, _y, _z), 'o' orientation */
    double goal[3];   /* 'c': absolute goal; 's', 'o': offset from the start */
    double min_jerk;  /* trajectory duration; 0: step goal */
} task_check;

static void rot_xyz(const double a[3], double R[9]) /* Rx(a0) Ry(a1) Rz(a2), column-major */
{
    const double c0 = cos(a[0]), s0 = sin(a[0]), c1 = cos(a[1]), s1 = sin(a[1]);
    const double c2 = cos(a[2]), s2 = sin(a[2]);
    const double X[9] = {1, 0, 0, 0, c0, s0, 0, -s0, c0}, Y[9] = {c1, 0, -s1, 0, 1, 0, s1, 0, c1};
    const double Z[9] = {c2, s2, 0, -s2, c2, 0, 0, 0, 1};
    double XY[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            XY[i + 3 * j] = 0;
            for (int l = 0; l < 3; ++l)
                XY[i + 3 * j] += X[i + 3 * l] * Y[l + 3 * j];
        }
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            R[i + 3 * j] = 0;
            for (int l = 0; l < 3; ++l)
                R[i + 3 * j] += XY[i + 3 * l] * Z[l + 3 * j];
        }
}

static void rot_exp_test(const double v[3], double R[9]) /* Rodrigues */
{
    const double th = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    const double a = th > 0 ? sin(th) / th : 1, b = th > 0 ? (1 - cos(th)) / (th * th) : 0.5;
    const double K[9] = {0, v[2], -v[1], -v[2], 0, v[0], v[1], -v[0], 0};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double kk = 0;
            for (int l = 0; l < 3; ++l)
                kk += K[i + 3 * l] * K[l + 3 * j];
            R[i + 3 * j] = (i == j) + a * K[i + 3 * j] + b * kk;
        }
}

/* Rotation vector of A B^T (angles well below pi here). */
static void rot_log_ab_t(const double A[9], const double B[9], double v[3])
{
    double E[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            E[i + 3 * j] = 0;
            for (int l = 0; l < 3; ++l)
                E[i + 3 * j] += A[i + 3 * l] * B[j + 3 * l];
        }
    const double c = fmax(-1.0, fmin(1.0, 0.5 * (E[0] + E[4] + E[8] - 1)));
    const double th = acos(c), f = th > 1e-12 ? th / (2 * sin(th)) : 0.5;
    v[0] = f * (E[2 + 3 * 1] - E[1 + 3 * 2]);
    v[1] = f * (E[0 + 3 * 2] - E[2 + 3 * 0]);
    v[2] = f * (E[1 + 3 * 0] - E[0 + 3 * 1]);
}

static double min_jerk_s(double t, double T)
{
    const double a = T > 0 ? fmin(t / T, 1.0) : 1.0;
    return T > 0 ? a * a * a * (10 - 15 * a + 6 * a * a) : 1.0;
}

static int task_column(const tlbf_table *t, const char *name, const char *suffix)
{
    char label[256];
    snprintf(label, sizeof label, "%s%s", name, suffix);
    int c = tlbf_table_find(t, label);
    if (c < 0) fail_msg("no column '%s' in the task file", label);
    return c;
}

/* Max deviation from the closed form over DIR/<variant>_task.sto:
 * dev[0] over coordinate and station rows, dev[1] over orientation rows. */
static void closed_form_deviation_from_file(const char *dir, const char *variant,
                                            const task_check *tasks, int n_tasks, double dev[2])
{
    char p[4400];
    snprintf(p, sizeof p, "%s/%s_task.sto", dir, variant);
    tlbf_table t;
    tlbf_error err = {0};
    if (tlbf_table_read(p, &t, &err)) fail_msg("%s", err.message);
    assert_true(t.n_rows > 10);
    assert_near(t.time[0], 0.0, 0.0);
    dev[0] = dev[1] = 0;
    static const char *const xyz[3] = {"_x", "_y", "_z"}, *const rxyz[3] = {"_rx", "_ry", "_rz"};
    for (int k = 0; k < n_tasks; ++k) {
        const task_check *tc = &tasks[k];
        const int rows = tc->kind == 'c' ? 1 : 3;
        int col[3];
        for (int i = 0; i < rows; ++i)
            col[i] = task_column(&t, tc->name,
                                 tc->kind == 'c'       ? ""
                                     : tc->kind == 's' ? xyz[i]
                                                       : rxyz[i]);
        double x0[3], R0[9];
        for (int i = 0; i < rows; ++i)
            x0[i] = t.data[col[i]];
        if (tc->kind == 'o') rot_xyz(x0, R0);
        for (int r = 0; r < t.n_rows; ++r) {
            const double tm = t.time[r], *row = t.data + (size_t)r * t.n_cols;
            const double decay = (1 + 10 * tm) * exp(-10 * tm), s = min_jerk_s(tm, tc->min_jerk);
            if (tc->kind == 'o') {
                double a[3] = {row[col[0]], row[col[1]], row[col[2]]}, R[9], E[9], Rd[9], e[3];
                const double v[3] = {s * tc->goal[0], s * tc->goal[1], s * tc->goal[2]};
                rot_xyz(a, R);
                rot_exp_test(v, E);
                for (int i = 0; i < 3; ++i)
                    for (int j = 0; j < 3; ++j) {
                        Rd[i + 3 * j] = 0;
                        for (int l = 0; l < 3; ++l)
                            Rd[i + 3 * j] += E[i + 3 * l] * R0[l + 3 * j];
                    }
                rot_log_ab_t(Rd, R, e);
                for (int i = 0; i < 3; ++i)
                    dev[1] =
                        fmax(dev[1], fabs(e[i] - (tc->min_jerk > 0 ? 0.0 : tc->goal[i] * decay)));
                continue;
            }
            for (int i = 0; i < rows; ++i) {
                const double goal = tc->kind == 'c' ? tc->goal[i] : x0[i] + tc->goal[i];
                const double xd = x0[i] + s * (goal - x0[i]);
                const double e = goal - row[col[i]];
                const double want = tc->min_jerk > 0 ? goal - xd : (goal - x0[i]) * decay;
                dev[0] = fmax(dev[0], fabs(e - want));
            }
        }
    }
    tlbf_table_free(&t);
}

#define HOLD_FOREARM_CHECK                                                                         \
    {"elbow_flexion", 'c', {0.5}, 0}, {"pro_sup", 'c', {0}, 0}, {"deviation", 'c', {0}, 0},        \
    {                                                                                              \
        "flexion", 'c', {0}, 0                                                                     \
    }

static tlbf_scenario fig7;
static tlbf_scenario_result fig7_res;
static int fig7_done;
static char fig7_dir[4200];

static void run_fig7(void)
{
    if (fig7_done) return;
    tlbf_error err = {0};
    int rc = tlbf_scenario_read(fig7_path, &fig7, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    snprintf(fig7_dir, sizeof fig7_dir, "%s", outdir("fig7"));
    tlbf_scenario_options opt = {fig7_dir, 0, 0};
    rc = tlbf_scenario_run(&fig7, &opt, &fig7_res, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    fig7_done = 1;
}

static void test_fig7_closed_loop(void **state)
{
    (void)state;
    run_fig7();
    assert_int_equal(fig7_res.n_variants, 2);
    for (int v = 0; v < 2; ++v) {
        const tlbf_variant_result *r = &fig7_res.v[v];
        print_message("%s: n=%d mc=%d np=%d, %ld steps, %ld evaluations, RTF %.1f\n", r->variant,
                      r->n, r->mc, r->np, r->steps, r->evaluations, r->real_time_factor);
        print_message("  max |e - e_closed_form|  %.3e rad\n", r->max_closed_form_error);
        print_message("  max |S_p tau|            %.3e N m (max |tau| %.3g)\n",
                      r->max_passive_torque, r->max_torque);
        print_message("  max |phi|                %.3e\n", r->max_constraint_error);
        print_message("  max |lambda law - lambda forward dynamics| %.3e\n",
                      r->max_lambda_mismatch);
        print_message("  max |J udot + Jdot u - f*| %.3e rad/s^2\n", r->max_task_accel_error);
        print_message("  final task error         %.3e rad\n", r->final_task_error);
        assert_int_equal(r->status, 0);
        assert_near(r->t_end, fig7.duration, 1e-12);
        assert_true(r->max_closed_form_error <
                    1e-6); /* recomputed from the files: test_fig7_files */
        assert_true(r->max_passive_torque <= 1e-12 * fmax(1.0, r->max_torque));
        assert_true(r->max_constraint_error < 1e-9);
        assert_true(r->max_task_accel_error < 1e-7);
        assert_true(r->max_lambda_mismatch < 1e-7 * fmax(1.0, r->max_torque));
        assert_true(r->final_task_error < 1e-3); /* 1.5 s = 15 time constants */
        assert_true(r->control_evaluations >= r->evaluations);
    }
    assert_int_equal(fig7_res.v[0].mc, 6);
    assert_int_equal(fig7_res.v[0].np, 6);
    assert_int_equal(fig7_res.v[1].np, 1);
    /* output files */
    const char *files[] = {"fig7.svg",
                           "fig7.png",
                           "summary.json",
                           "constrained_q.sto",
                           "constrained_u.sto",
                           "constrained_task.sto",
                           "constrained_tau.sto",
                           "constrained_lambda.sto",
                           "constrained_checks.sto",
                           "simple_q.sto",
                           "simple_tau.sto",
                           "constrained_response.svg",
                           "simple_response.png"};
    for (size_t i = 0; i < sizeof files / sizeof files[0]; ++i) {
        if (!exists(fig7_dir, files[i])) print_message("missing %s/%s\n", fig7_dir, files[i]);
        assert_true(exists(fig7_dir, files[i]));
    }
}

/* The written files, checked against references computed here. */
static void test_fig7_files(void **state)
{
    (void)state;
    run_fig7();
    tlbf_error err = {0};
    const char *vars[2] = {"constrained", "simple"};
    const char *task[3] = {"elv_angle", "shoulder_elv", "shoulder_rot"};
    const double q0[3] = {0.3, 0.5, 0.0}, qg[3] = {0.8, 1.2, -0.4};
    /* eq. (37) slopes on shoulder_elv (MATH 5.1, from the Holzbaur/MoBL couplers) */
    const char *girdle[5] = {"sternoclavicular_r2", "sternoclavicular_r3", "acromioclavicular_r2",
                             "acromioclavicular_r3", "acromioclavicular_r1"};
    /* the slopes as the shipped model states them (MATH 5.1 gives them to 6 digits) */
    double slope[5];
    {
        tlbf_model_desc md;
        tlbf_notes notes = {0};
        assert_int_equal(tlbf_model_read(model_path, "constrained", NULL, &md, &notes, &err), 0);
        tlbf_notes_free(&notes);
        for (int i = 0; i < 5; ++i) {
            int dc = tlbf_model_find_coordinate(&md, girdle[i]), found = 0;
            for (int c = 0; c < md.n_couplings; ++c)
                if (md.couplings[c].dependent == dc) {
                    assert_int_equal(md.couplings[c].function.type, TLBF_FN_LINEAR);
                    slope[i] = md.couplings[c].function.c[0] * md.couplings[c].function.scale;
                    found = 1;
                }
            assert_true(found);
        }
        tlbf_model_desc_free(&md);
    }
    for (int v = 0; v < 2; ++v) {
        char p[4400];
        tlbf_table q, tau;
        snprintf(p, sizeof p, "%s/%s_q.sto", fig7_dir, vars[v]);
        assert_int_equal(tlbf_table_read(p, &q, &err), 0);
        snprintf(p, sizeof p, "%s/%s_tau.sto", fig7_dir, vars[v]);
        assert_int_equal(tlbf_table_read(p, &tau, &err), 0);
        assert_int_equal(q.n_rows, (int)lround(fig7.duration / fig7.output_interval) + 1);
        assert_int_equal(tau.n_rows, q.n_rows);
        double cf = 0, cons = 0, sp = 0, tmax = 0;
        int ci[3], gi[5], c8 = tlbf_table_find(&q, "shoulder1_r2");
        for (int i = 0; i < 3; ++i) {
            ci[i] = tlbf_table_find(&q, task[i]);
            assert_true(ci[i] >= 0);
        }
        for (int i = 0; i < 5; ++i) {
            gi[i] = tlbf_table_find(&q, girdle[i]);
            assert_true(gi[i] >= 0);
        }
        assert_true(c8 >= 0);
        /* girdle defaults (simple: locked there, constrained: intercepts of (37)) */
        double g0[5];
        for (int i = 0; i < 5; ++i)
            g0[i] = q.data[gi[i]] - (v == 0 ? slope[i] * q.data[ci[1]] : 0.0);
        for (int r = 0; r < q.n_rows; ++r) {
            double t = q.time[r];
            const double *row = q.data + (size_t)r * q.n_cols;
            for (int i = 0; i < 3; ++i) {
                double e = qg[i] - row[ci[i]];
                cf = fmax(cf, fabs(e - crit(qg[i] - q0[i], 0.0, 10.0, t)));
            }
            for (int i = 0; i < 5; ++i)
                cons =
                    fmax(cons, fabs(row[gi[i]] - g0[i] - (v == 0 ? slope[i] * row[ci[1]] : 0.0)));
            cons = fmax(cons, fabs(row[c8] + row[ci[0]]));
            const double *tr = tau.data + (size_t)r * tau.n_cols;
            for (int c = 0; c < tau.n_cols; ++c)
                tmax = fmax(tmax, fabs(tr[c]));
            for (int i = 0; i < 5 && v == 0; ++i) {
                char lab[128];
                snprintf(lab, sizeof lab, "%s_moment", girdle[i]);
                int c = tlbf_table_find(&tau, lab);
                assert_true(c >= 0);
                sp = fmax(sp, fabs(tr[c]));
            }
            int c = tlbf_table_find(&tau, "shoulder1_r2_moment");
            assert_true(c >= 0);
            sp = fmax(sp, fabs(tr[c]));
        }
        print_message(
            "%s (from the files): max |e - closed form| %.3e rad, max constraint residual "
            "(eq. 37) %.3e, max |S_p tau| %.3e of max |tau| %.3g\n",
            vars[v], cf, cons, sp, tmax);
        /* the files hold 10 significant digits at least; 1e-6 is the requirement */
        assert_below(cf, 1e-6);
        assert_below(cons, 1e-9);
        assert_true(sp <= 1e-12 * fmax(1.0, tmax));
        tlbf_table_free(&q);
        tlbf_table_free(&tau);
    }
}

/* System state from a row of the written q/u files (description order). */
static void set_row(const tlbf_system *sys, tlbf_state *st, const tlbf_table *q,
                    const tlbf_table *u, int r, double *qs, double *us)
{
    tlbf_error err = {0};
    int n = tlbf_system_n(sys);
    for (int i = 0; i < n; ++i) {
        const char *name = tlbf_system_coordinate_name(sys, i);
        int c = tlbf_table_find(q, name);
        assert_true(c >= 0);
        qs[i] = q->data[(size_t)r * q->n_cols + c];
        us[i] = u->data[(size_t)r * u->n_cols + c];
    }
    assert_int_equal(tlbf_state_set_q(sys, st, qs, &err), 0);
    assert_int_equal(tlbf_state_set_u(sys, st, us, &err), 0);
}

/* What MATH 5.3 says about tau9, tested on the Fig. 7 run:
 * (a) exactly: the passive-joint solve adds the girdle's share of the task force
 *     (tau - Gamma_par = Phi^T nu) to tau6 and tau7 only; on tau9 it is zero, because
 *     no constraint row involves q9 (the column of Phi for q9 is zero);
 * (b) hence tau9 = [M qdd + b + g]_9 in both models, and the constrained-vs-simple
 *     difference of tau9 is entirely the difference of that row between the two
 *     models for the same joint motion (the girdle, moved by the constraints, carries
 *     and rotates the glenohumeral frame: gravity and inertia coupling), which this
 *     test splits into its gravity part and the rest and reports. */
static void fig7_tau9_analysis(const double *d, const double *m0)
{
    tlbf_error err = {0};
    const char *vars[2] = {"constrained", "simple"};
    tlbf_model_desc desc[2];
    tlbf_system *sys[2];
    tlbf_state *st[2];
    tlbf_table q[2], u[2], tau[2];
    for (int v = 0; v < 2; ++v) {
        tlbf_notes notes = {0};
        assert_int_equal(tlbf_model_read(model_path, vars[v], NULL, &desc[v], &notes, &err), 0);
        tlbf_notes_free(&notes);
        assert_int_equal(tlbf_system_build(&desc[v], &sys[v], &err), 0);
        assert_int_equal(tlbf_state_create(sys[v], &st[v], &err), 0);
        char p[4400];
        snprintf(p, sizeof p, "%s/%s_q.sto", fig7_dir, vars[v]);
        assert_int_equal(tlbf_table_read(p, &q[v], &err), 0);
        snprintf(p, sizeof p, "%s/%s_u.sto", fig7_dir, vars[v]);
        assert_int_equal(tlbf_table_read(p, &u[v], &err), 0);
        snprintf(p, sizeof p, "%s/%s_tau.sto", fig7_dir, vars[v]);
        assert_int_equal(tlbf_table_read(p, &tau[v], &err), 0);
    }
    /* the controller of the constrained model, rebuilt here from the algebra API */
    const tlbf_system *S = sys[0];
    int n = tlbf_system_n(S), mc = tlbf_system_nc(S);
    const char *tn[7] = {"elv_angle", "shoulder_elv", "shoulder_rot", "elbow_flexion",
                         "pro_sup",   "deviation",    "flexion"};
    tlbf_task tk = {TLBF_TASK_COORDINATES, "all", 7, {0}, 0, {0, 0, 0}};
    for (int i = 0; i < 7; ++i)
        tk.coords[i] = tlbf_system_find_coordinate(S, tn[i]);
    tlbf_task_stack stack = {1, &tk, 7};
    tlbf_control *ctl = NULL;
    tlbf_control_buffers buf;
    int pidx[6], np = 0;
    const char *pn[6] = {"sternoclavicular_r2",  "sternoclavicular_r3",  "acromioclavicular_r1",
                         "acromioclavicular_r2", "acromioclavicular_r3", "shoulder1_r2"};
    for (int i = 0; i < 6; ++i)
        pidx[np++] = tlbf_system_find_coordinate(S, pn[i]);
    assert_int_equal(tlbf_control_alloc(n, mc, 7, &ctl, &err), 0);
    assert_int_equal(tlbf_control_set_passive(ctl, np, pidx, &err), 0);
    assert_int_equal(tlbf_control_buffers_alloc(S, &stack, &buf, &err), 0);
    double qs[16], us[16], g0[16], g1[16], fstar[7];
    int i6 = tlbf_system_find_coordinate(S, "elv_angle"),
        i7 = tlbf_system_find_coordinate(S, "shoulder_elv");
    int i9 = tlbf_system_find_coordinate(S, "shoulder_rot");
    int j9 = tlbf_system_find_coordinate(sys[1], "shoulder_rot");
    int c9[2] = {tlbf_table_find(&tau[0], "shoulder_rot_moment"),
                 tlbf_table_find(&tau[1], "shoulder_rot_moment")};
    const double goal[7] = {0.8, 1.2, -0.4, 0.5, 0, 0, 0};
    double share9 = 0, share6 = 0, share7 = 0, redo = 0, dg9 = 0, drest9 = 0, d9 = 0;
    double end_d[3] = {0, 0, 0}, end_t[3] = {0, 0, 0};
    int c67[2][2] = {{tlbf_table_find(&tau[0], "elv_angle_moment"),
                      tlbf_table_find(&tau[0], "shoulder_elv_moment")},
                     {tlbf_table_find(&tau[1], "elv_angle_moment"),
                      tlbf_table_find(&tau[1], "shoulder_elv_moment")}};
    for (int r = 0; r < q[0].n_rows; ++r) {
        set_row(S, st[0], &q[0], &u[0], r, qs, us);
        assert_int_equal(tlbf_control_eval(S, st[0], &stack, &buf, ctl, &err), 0);
        for (int i = 0; i < 7; ++i)
            fstar[i] = 100 * (goal[i] - buf.x[i]) - 20 * buf.xdot[i];
        assert_int_equal(tlbf_control_law(ctl, fstar, NULL, NULL, NULL, NULL, &err), 0);
        /* the rebuilt torque equals the one the run wrote */
        for (int i = 0; i < n; ++i) {
            char lab[128];
            snprintf(lab, sizeof lab, "%s_moment", tlbf_system_coordinate_name(S, i));
            int c = tlbf_table_find(&tau[0], lab);
            redo = fmax(redo, fabs(ctl->tau[i] - tau[0].data[(size_t)r * tau[0].n_cols + c]));
        }
        share6 = fmax(share6, fabs(ctl->tau[i6] - ctl->Gamma_par[i6]));
        share7 = fmax(share7, fabs(ctl->tau[i7] - ctl->Gamma_par[i7]));
        share9 = fmax(share9, fabs(ctl->tau[i9] - ctl->Gamma_par[i9]));
        assert_int_equal(tlbf_gravity(S, st[0], g0, &err), 0);
        set_row(sys[1], st[1], &q[1], &u[1], r, qs, us);
        assert_int_equal(tlbf_gravity(sys[1], st[1], g1, &err), 0);
        double t0 = tau[0].data[(size_t)r * tau[0].n_cols + c9[0]],
               t1 = tau[1].data[(size_t)r * tau[1].n_cols + c9[1]];
        d9 = fmax(d9, fabs(t0 - t1));
        dg9 = fmax(dg9, fabs(g0[i9] - g1[j9]));
        drest9 = fmax(drest9, fabs((t0 - g0[i9]) - (t1 - g1[j9])));
        if (r == q[0].n_rows - 1) { /* at rest at the goal (15 time constants) */
            for (int j = 0; j < 2; ++j) {
                end_t[j] = tau[0].data[(size_t)r * tau[0].n_cols + c67[0][j]];
                end_d[j] = end_t[j] - tau[1].data[(size_t)r * tau[1].n_cols + c67[1][j]];
            }
            end_t[2] = t0;
            end_d[2] = t0 - t1;
        }
    }
    print_message("girdle's share of the task force, max |tau - Gamma_par|: tau6 %.4f, tau7 %.4f, "
                  "tau9 %.3e N m\n",
                  share6, share7, share9);
    print_message("tau rebuilt from the written states vs written tau: %.3e N m\n", redo);
    print_message(
        "tau9 constrained - simple: max %.4f N m (%.1f%% of max |tau9|); gravity part max %.4f, "
        "inertial part (M qdd + b) max %.4f N m\n",
        d9, 100 * d9 / m0[2], dg9, drest9);
    print_message(
        "at rest at the goal (t = %.2f s): constrained tau6 %.4f tau7 %.4f tau9 %.4f N m; "
        "constrained - simple: %.4f, %.4f, %.4f N m\n",
        q[0].time[q[0].n_rows - 1], end_t[0], end_t[1], end_t[2], end_d[0], end_d[1], end_d[2]);
    /* (a): exactly zero share on tau9, large on tau6 and tau7 */
    assert_true(share9 <= 1e-12 * fmax(1.0, share7));
    assert_true(share7 > 0.05 * m0[1]);
    assert_true(share6 > 1e-3);
    assert_below(redo, 1e-8);
    /* (b): the tau9 difference is the model difference of row 9 of the inverse dynamics */
    assert_near(d[2], d9, 1e-9 * fmax(1.0, d9));
    /* what holds about "identical tau9" on this model, measured: during the motion the
     * tau9 difference is inertial (the girdle accelerates with q7 and carries the
     * glenohumeral frame), the gravity part is small; at rest at the goal the tau9
     * difference is a small fraction of the tau7 difference (the girdle's weight share) */
    assert_true(drest9 > 5 * dg9);
    assert_near(end_d[2], 0.0, 0.05 * fabs(end_d[1]));
    assert_true(fabs(end_d[1]) > 0.1 * fabs(end_t[1]));
    for (int v = 0; v < 2; ++v) {
        tlbf_table_free(&q[v]);
        tlbf_table_free(&u[v]);
        tlbf_table_free(&tau[v]);
        tlbf_state_free(st[v]);
        tlbf_system_free(sys[v]);
        tlbf_model_desc_free(&desc[v]);
    }
    tlbf_control_buffers_free(&buf);
    tlbf_control_free(ctl);
}

/* max over rows of |a - b| and of |a|, |b| for column `label` of two tables
 * on the same rows */
static void column_diff(const tlbf_table *a, const tlbf_table *b, const char *label, double *dmax,
                        double *amax, double *bmax)
{
    int ca = tlbf_table_find(a, label), cb = tlbf_table_find(b, label);
    if (ca < 0 || cb < 0) fail_msg("no column '%s'", label);
    assert_int_equal(a->n_rows, b->n_rows);
    *dmax = *amax = *bmax = 0;
    for (int r = 0; r < a->n_rows; ++r) {
        assert_near(a->time[r], b->time[r], 1e-12);
        double va = a->data[(size_t)r * a->n_cols + ca], vb = b->data[(size_t)r * b->n_cols + cb];
        *dmax = fmax(*dmax, fabs(va - vb));
        *amax = fmax(*amax, fabs(va));
        *bmax = fmax(*bmax, fabs(vb));
    }
}

/* Fig. 7 torques: constrained vs simple for the identical task motion, from
 * the written task and torque files (the driver's own comparison must agree). */
static void test_fig7_torques(void **state)
{
    (void)state;
    run_fig7();
    const tlbf_scenario_result *r = &fig7_res;
    assert_int_equal(r->n_compare, 3);
    tlbf_table task[2], tau[2];
    tlbf_error err = {0};
    const char *vars[2] = {"constrained", "simple"};
    for (int v = 0; v < 2; ++v) {
        char p[4400];
        snprintf(p, sizeof p, "%s/%s_task.sto", fig7_dir, vars[v]);
        assert_int_equal(tlbf_table_read(p, &task[v], &err), 0);
        snprintf(p, sizeof p, "%s/%s_tau.sto", fig7_dir, vars[v]);
        assert_int_equal(tlbf_table_read(p, &tau[v], &err), 0);
    }
    /* every task row: the value columns (four columns per row) */
    double dx = 0, unused0, unused1;
    assert_int_equal(task[0].n_cols % 4, 0);
    for (int c = 0; c < task[0].n_cols; c += 4) {
        double di;
        column_diff(&task[1], &task[0], task[0].labels[c], &di, &unused0, &unused1);
        dx = fmax(dx, di);
    }
    print_message("max |x_simple - x_constrained| = %.3e rad from the files (driver %.3e): "
                  "identical task motion\n",
                  dx, r->max_dx[1]);
    assert_below(dx, 2e-6);
    assert_near(r->max_dx[1], dx, 1e-12);
    double d[3], m0[3], m1[3];
    for (int j = 0; j < 3; ++j) {
        char label[128];
        snprintf(label, sizeof label, "%s_moment", fig7.figure_torques[j]);
        column_diff(&tau[0], &tau[1], label, &d[j], &m0[j], &m1[j]);
        print_message("tau %-13s max |constrained| %8.4f  max |simple| %8.4f  max |difference| "
                      "%8.4f N m (%.1f%%)\n",
                      fig7.figure_torques[j], m0[j], m1[j], d[j], 100 * d[j] / m0[j]);
        /* the driver compares the same samples at full precision */
        assert_near(r->max_dtau[1 * 3 + j], d[j], 1e-9 * fmax(1.0, m0[j]));
        assert_near(r->max_tau[0 * 3 + j], m0[j], 1e-9 * fmax(1.0, m0[j]));
    }
    for (int v = 0; v < 2; ++v) {
        tlbf_table_free(&task[v]);
        tlbf_table_free(&tau[v]);
    }
    /* tau6 and tau7 differ substantially: the girdle's share of the task force goes to them */
    assert_true(d[0] > 0.05 * m0[0]);
    assert_true(d[1] > 0.05 * m0[1]);
    fig7_tau9_analysis(d, m0);
}

/* A scenario on the shipped shoulder from a JSON text (model path relative to models/scenarios). */
static int run_text(const char *text, const char *out, tlbf_scenario_result *res, tlbf_error *err)
{
    tlbf_scenario sc;
    memset(res, 0, sizeof *res);
    int rc = tlbf_scenario_read_string(text, "test.json", models_dir, &sc, err);
    if (rc) return rc;
    tlbf_scenario_options opt = {out, 1, 0};
    rc = tlbf_scenario_run(&sc, &opt, res, err);
    tlbf_scenario_free(&sc);
    return rc;
}

#define SHOULDER_HEAD                                                                              \
    "{\"scenario\": \"t\", \"model\": \"../shoulder_desapio13.json\",                          \
      \"passive\": [\"sternoclavicular_r2\", \"sternoclavicular_r3\", \"acromioclavicular_r1\",     \
                  \"acromioclavicular_r2\", \"acromioclavicular_r3\", \"shoulder1_r2\"],           \
      \"initial\": {\"q\": {\"elv_angle\": 0.3, \"shoulder_elv\": 0.5, \"elbow_flexion\": 0.5}}, "

#define HOLD_FOREARM                                                                               \
    "{\"name\": \"hold\", \"type\": \"coordinates\", \"coordinates\": [\"elbow_flexion\", \"pro_sup\", \
      \"deviation\", \"flexion\"], \"goal\": [0.5, 0, 0, 0], \"kp\": 100, \"kv\": 20}"

/* The same closed loop with a station task on the hand (3-D critically damped),
 * and with a frame-orientation task on the humerus. */
static void test_hand_station_and_orientation(void **state)
{
    (void)state;
    const char *cases[2] = {
        SHOULDER_HEAD
        "\"variants\": [\"constrained\", \"simple\"], \"tasks\": ["
        "{\"name\": \"hand\", \"type\": \"station\", \"body\": \"hand\", \"point\": [0, -0.08, 0],"
        " \"goal_offset\": [-0.05, 0.05, 0.05], \"kp\": 100, \"kv\": 20},"
        "{\"name\": \"pointing\", \"type\": \"coordinates\", \"coordinates\": [\"shoulder_rot\"], "
        "\"goal\": [-0.2]},"
        "{\"name\": \"wrist\", \"type\": \"coordinates\", \"coordinates\": [\"pro_sup\", "
        "\"deviation\", \"flexion\"],"
        " \"goal\": [0, 0, 0]}], \"duration\": 1.2, \"integrator\": {\"accuracy\": 1e-10}}",
        SHOULDER_HEAD "\"tasks\": ["
                      "{\"name\": \"humerus\", \"type\": \"orientation\", \"body\": \"humerus\","
                      " \"goal_offset\": [0.3, -0.2, 0.25], \"kp\": 100, \"kv\": 20}, " HOLD_FOREARM
                      "],"
                      " \"duration\": 1.2, \"integrator\": {\"accuracy\": 1e-10}}"};
    const task_check checks[2][5] = {{{"hand", 's', {-0.05, 0.05, 0.05}, 0},
                                      {"shoulder_rot", 'c', {-0.2}, 0},
                                      {"pro_sup", 'c', {0}, 0},
                                      {"deviation", 'c', {0}, 0},
                                      {"flexion", 'c', {0}, 0}},
                                     {{"humerus", 'o', {0.3, -0.2, 0.25}, 0}, HOLD_FOREARM_CHECK}};
    for (int c = 0; c < 2; ++c) {
        tlbf_scenario_result res;
        tlbf_error err = {0};
        const char *dir = outdir(c ? "orientation" : "hand");
        int rc = run_text(cases[c], dir, &res, &err);
        if (rc) print_message("%s\n", err.message);
        assert_int_equal(rc, 0);
        for (int v = 0; v < res.n_variants; ++v) {
            const tlbf_variant_result *r = &res.v[v];
            print_message(
                "%s %s: max |e - closed form| %.3e (orientation rows %.3e), final |e| %.3e, "
                "max |S_p tau| %.2e of %.3g, max |phi| %.2e, %ld evaluations\n",
                c ? "humerus orientation" : "hand station", r->variant, r->max_closed_form_error,
                r->max_closed_form_error_orientation, r->final_task_error, r->max_passive_torque,
                r->max_torque, r->max_constraint_error, r->evaluations);
            assert_int_equal(r->status, 0);
            double dev[2];
            closed_form_deviation_from_file(dir, r->variant, checks[c], 5, dev);
            print_message("  from the written task file: max |e - closed form| %.3e (orientation "
                          "rows %.3e)\n",
                          dev[0], dev[1]);
            assert_near(dev[0], 0.0, 1e-6);
            assert_near(dev[1], 0.0, 1e-6);
            assert_true(r->final_task_error < 1e-3);
            assert_true(r->max_passive_torque <= 1e-12 * fmax(1.0, r->max_torque));
            assert_true(r->max_constraint_error < 1e-9);
            assert_true(r->max_task_accel_error < 1e-7);
        }
        /* the hand really moved by the commanded offset: |x(T) - x(0)| ~ |offset| */
        if (c == 0) {
            const tlbf_variant_result *r = &res.v[0];
            double d2 = 0, o[3] = {-0.05, 0.05, 0.05};
            for (int i = 0; i < 3; ++i) {
                double dx = r->x[(size_t)(r->n_samples - 1) * r->k + i] - r->x[i];
                d2 += (dx - o[i]) * (dx - o[i]);
            }
            print_message("hand displacement error at the end: %.3e m\n", sqrt(d2));
            assert_below(sqrt(d2), 1e-4);
        }
        tlbf_scenario_result_free(&res);
    }
}

/* Fixed control rate with zero-order hold: S_p tau = 0 still holds exactly; the
 * closed-form deviation is O(1/rate) and shrinks as the rate grows. */
static void test_zero_order_hold(void **state)
{
    (void)state;
    double dev[2];
    const double rate[2] = {200, 2000};
    for (int c = 0; c < 2; ++c) {
        char text[4096];
        snprintf(text, sizeof text,
                 SHOULDER_HEAD "\"tasks\": [{\"name\": \"p\", \"type\": \"coordinates\","
                               " \"coordinates\": [\"elv_angle\", \"shoulder_elv\", "
                               "\"shoulder_rot\"], \"goal\": [0.8, 1.2, -0.4]}, " HOLD_FOREARM
                               "], \"duration\": 0.4, \"control\": {\"rate\": %g},"
                               " \"integrator\": {\"accuracy\": 1e-9}}",
                 rate[c]);
        tlbf_scenario_result res;
        tlbf_error err = {0};
        const char *dir = outdir(c ? "zoh2000" : "zoh200");
        int rc = run_text(text, dir, &res, &err);
        if (rc) print_message("%s\n", err.message);
        assert_int_equal(rc, 0);
        const tlbf_variant_result *r = &res.v[0];
        const task_check checks[7] = {{"elv_angle", 'c', {0.8}, 0},
                                      {"shoulder_elv", 'c', {1.2}, 0},
                                      {"shoulder_rot", 'c', {-0.4}, 0},
                                      HOLD_FOREARM_CHECK};
        double d2[2];
        closed_form_deviation_from_file(dir, r->variant, checks, 7, d2);
        dev[c] = d2[0];
        print_message(
            "control at %g Hz (hold): max |e - closed form| %.3e rad from the task file "
            "(driver: %.3e), %ld control / %ld dynamics evaluations, max |S_p tau| %.2e\n",
            rate[c], dev[c], r->max_closed_form_error, r->control_evaluations, r->evaluations,
            r->max_passive_torque);
        assert_int_equal(r->status, 0);
        assert_true(r->max_passive_torque <= 1e-12 * fmax(1.0, r->max_torque));
        assert_true(r->max_constraint_error < 1e-9);
        assert_true(r->control_evaluations < r->evaluations);
        tlbf_scenario_result_free(&res);
    }
    assert_below(dev[1], dev[0] / 4); /* first order in the hold interval */
    assert_below(dev[0], 5e-2);
}

/* Bad scenarios: a clear error before anything is simulated (no output folder). */
static void test_bad_scenarios(void **state)
{
    (void)state;
    struct {
        const char *what, *task, *expect;
        int code;
    } bad[] = {
        {"unknown coordinate",
         "{\"type\": \"coordinates\", \"coordinates\": [\"elv_angle\", \"shoulder_elevation\"], "
         "\"goal\": [0.5, 1]}",
         "unknown coordinate 'shoulder_elevation'", TLBF_EINVAL},
        {"unknown body",
         "{\"type\": \"station\", \"body\": \"hand_r\", \"goal_offset\": [0, 0.1, 0]}",
         "unknown body 'hand_r'", TLBF_EINVAL},
        {"task incompatible with the constraints (q1 = c1 q7 on the manifold)",
         "{\"type\": \"coordinates\", \"coordinates\": [\"shoulder_elv\", "
         "\"sternoclavicular_r2\"], \"goal\": [1.0, -0.2]}",
         "J Theta", TLBF_ERANK},
        {"negative gain",
         "{\"type\": \"coordinates\", \"coordinates\": [\"elv_angle\"], \"goal\": [0.5], \"kp\": "
         "-100}",
         "non-negative", TLBF_EINVAL},
        {"negative velocity gain (per row)",
         "{\"type\": \"coordinates\", \"coordinates\": [\"elv_angle\", \"shoulder_elv\"], "
         "\"goal\": [0.5, 1], \"kv\": [20, -1]}",
         "kv[1]", TLBF_EINVAL},
        {"goal outside the coordinate range",
         "{\"type\": \"coordinates\", \"coordinates\": [\"shoulder_rot\"], \"goal\": [1.2]}",
         "outside the coordinate's range", TLBF_EINVAL},
        {"goal offset leaving the range",
         "{\"type\": \"coordinates\", \"coordinates\": [\"shoulder_elv\"], \"goal_offset\": "
         "[-0.8]}",
         "outside the coordinate's range", TLBF_EINVAL},
        {"task on a coordinate locked in the variant",
         "{\"type\": \"coordinates\", \"coordinates\": [\"acromioclavicular_r3\"], \"goal\": "
         "[0.3]}",
         "locked", TLBF_EINVAL},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        char text[4096];
        snprintf(text, sizeof text,
                 SHOULDER_HEAD "\"variants\": [\"constrained\", \"%s\"], \"tasks\": [%s],"
                               " \"duration\": 0.2}",
                 i == 7 ? "simple" : "constrained", bad[i].task);
        char out[4300];
        snprintf(out, sizeof out, "%s/bad%zu", tlbf_test_tmpdir(), i);
        tlbf_scenario_result res;
        tlbf_error err = {0};
        int rc = run_text(text, out, &res, &err);
        print_message("%-62s -> %d: %s\n", bad[i].what, rc, err.message);
        assert_int_equal(rc, bad[i].code);
        assert_non_null(strstr(err.message, bad[i].expect));
        struct stat sb;
        assert_true(stat(out, &sb) != 0); /* nothing was simulated or written */
        tlbf_scenario_result_free(&res);
    }
    /* unknown passive coordinate, initial value out of range, dependent initial value */
    const char *other[3][2] = {{"{\"scenario\": \"t\", \"model\": \"../shoulder_desapio13.json\", "
                                "\"passive\": [\"scapula_r1\"],"
                                " \"tasks\": [{\"type\": \"coordinates\", \"coordinates\": "
                                "[\"elv_angle\"], \"goal\": [0.5]}]}",
                                "unknown coordinate 'scapula_r1'"},
                               {"{\"scenario\": \"t\", \"model\": \"../shoulder_desapio13.json\", "
                                "\"initial\": {\"q\": {\"shoulder_elv\": -0.5}},"
                                " \"tasks\": [{\"type\": \"coordinates\", \"coordinates\": "
                                "[\"elv_angle\"], \"goal\": [0.5]}]}",
                                "outside the coordinate's range"},
                               {"{\"scenario\": \"t\", \"model\": \"../shoulder_desapio13.json\", "
                                "\"initial\": {\"q\": {\"sternoclavicular_r2\": -0.1}},"
                                " \"tasks\": [{\"type\": \"coordinates\", \"coordinates\": "
                                "[\"elv_angle\"], \"goal\": [0.5]}]}",
                                "set by a coupling"}};
    for (int i = 0; i < 3; ++i) {
        tlbf_scenario_result res;
        tlbf_error err = {0};
        int rc = run_text(other[i][0], NULL, &res, &err);
        print_message("%-62s -> %d: %s\n", other[i][1], rc, err.message);
        assert_int_equal(rc, TLBF_EINVAL);
        assert_non_null(strstr(err.message, other[i][1]));
        tlbf_scenario_result_free(&res);
    }
}

/* A run that diverges (here: an initial speed that drives the task error past the
 * scenario's bound) stops with a message and keeps the results written so far. */
static void test_divergence_keeps_results(void **state)
{
    (void)state;
    const char *text =
        "{\"scenario\": \"t\", \"model\": \"../shoulder_desapio13.json\","
        " \"passive\": [\"sternoclavicular_r2\", \"sternoclavicular_r3\", \"acromioclavicular_r1\","
        " \"acromioclavicular_r2\", \"acromioclavicular_r3\", \"shoulder1_r2\"],"
        " \"initial\": {\"q\": {\"elv_angle\": 0.3, \"shoulder_elv\": 0.5, \"elbow_flexion\": 0.5},"
        "             \"u\": {\"shoulder_elv\": -6.0}},"
        " \"tasks\": [{\"type\": \"coordinates\", \"coordinates\": [\"elv_angle\", "
        "\"shoulder_elv\","
        " \"shoulder_rot\"], \"goal\": [0.8, 1.2, -0.4]}, " HOLD_FOREARM "],"
        " \"duration\": 1.0, \"output\": {\"interval\": 0.005},"
        " \"divergence\": {\"max_task_error\": 0.75}}";
    const char *out = outdir("diverge");
    tlbf_scenario_result res;
    tlbf_error err = {0};
    int rc = run_text(text, out, &res, &err);
    print_message("-> %d: %s\n", rc, err.message);
    assert_int_equal(rc, TLBF_EDIVERGED);
    assert_non_null(strstr(err.message, "exceeds the bound"));
    assert_non_null(strstr(err.message, "kept"));
    const tlbf_variant_result *r = &res.v[0];
    assert_int_equal(r->status, TLBF_EDIVERGED);
    assert_true(r->t_end > 0 && r->t_end < 0.5);
    /* the files hold the rows up to the stop, with a patched header */
    char p[4400];
    snprintf(p, sizeof p, "%s/default_q.sto", out);
    tlbf_table t;
    assert_int_equal(tlbf_table_read(p, &t, &err), 0);
    print_message("kept %d rows up to t = %.4f s (stopped at %.4f s)\n", t.n_rows,
                  t.time[t.n_rows - 1], r->t_end);
    assert_int_equal(t.n_rows, r->n_samples);
    assert_near(t.time[t.n_rows - 1], r->t_end, 1e-12);
    tlbf_table_free(&t);
    assert_true(exists(out, "summary.json"));
    tlbf_scenario_result_free(&res);
}

/* Commanded constraint forces (MATH 4.1) with the girdle actuated (only q8 passive):
 * the multipliers of the five girdle couplings follow the command exactly, the
 * task still follows the closed form, and S_p tau = 0 for q8. With all six passive
 * the command is refused before the run (the passive condition fixes every multiplier). */
static void test_constraint_force_command(void **state)
{
    (void)state;
    const char *fmt =
        "{\"scenario\": \"t\", \"model\": \"../shoulder_desapio13.json\", \"passive\": [%s],"
        " \"initial\": {\"q\": {\"elv_angle\": 0.3, \"shoulder_elv\": 0.5, \"elbow_flexion\": "
        "0.5}},"
        " \"constraint_force\": {\"sternoclavicular_r2_con\": 2.5, \"acromioclavicular_r3_con\": "
        "-1.0},"
        " \"tasks\": [{\"type\": \"coordinates\", \"coordinates\": [\"elv_angle\", "
        "\"shoulder_elv\","
        " \"shoulder_rot\"], \"goal\": [0.8, 1.2, -0.4]}, " HOLD_FOREARM "], \"duration\": 0.5,"
        " \"output\": {\"interval\": 0.01}, \"integrator\": {\"accuracy\": 1e-10}}";
    char text[4096];
    snprintf(text, sizeof text, fmt, "\"shoulder1_r2\"");
    const char *out = outdir("lambda_d");
    tlbf_scenario_result res;
    tlbf_error err = {0};
    int rc = run_text(text, out, &res, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    const tlbf_variant_result *r = &res.v[0];
    const task_check checks[7] = {{"elv_angle", 'c', {0.8}, 0},
                                  {"shoulder_elv", 'c', {1.2}, 0},
                                  {"shoulder_rot", 'c', {-0.4}, 0},
                                  HOLD_FOREARM_CHECK};
    double cf[2];
    closed_form_deviation_from_file(out, r->variant, checks, 7, cf);
    print_message("from the written task file: max |e - closed form| %.3e rad\n", cf[0]);
    assert_near(cf[0], 0.0, 1e-6);
    assert_true(r->max_passive_torque <= 1e-12 * fmax(1.0, r->max_torque));
    assert_true(r->max_lambda_mismatch < 1e-8);
    char p[4400];
    snprintf(p, sizeof p, "%s/default_lambda.sto", out);
    tlbf_table t;
    assert_int_equal(tlbf_table_read(p, &t, &err), 0);
    int c1 = tlbf_table_find(&t, "sternoclavicular_r2_con"),
        c5 = tlbf_table_find(&t, "acromioclavicular_r3_con");
    int c0 = tlbf_table_find(&t, "sternoclavicular_r3_con");
    assert_true(c1 >= 0 && c5 >= 0 && c0 >= 0);
    double dev = 0, other = 0;
    for (int i = 0; i < t.n_rows; ++i) {
        dev = fmax(dev, fabs(t.data[(size_t)i * t.n_cols + c1] - 2.5));
        dev = fmax(dev, fabs(t.data[(size_t)i * t.n_cols + c5] + 1.0));
        other = fmax(other, fabs(t.data[(size_t)i * t.n_cols + c0]));
    }
    print_message(
        "commanded multipliers met to %.3e N m over %d rows (an uncommanded one reaches %.3f)\n",
        dev, t.n_rows, other);
    assert_below(dev, 1e-9);
    tlbf_table_free(&t);
    tlbf_scenario_result_free(&res);
    snprintf(text, sizeof text, fmt,
             "\"sternoclavicular_r2\", \"sternoclavicular_r3\", \"acromioclavicular_r1\", "
             "\"acromioclavicular_r2\", \"acromioclavicular_r3\", \"shoulder1_r2\"");
    rc = run_text(text, NULL, &res, &err);
    print_message("all passive -> %d: %s\n", rc, err.message);
    assert_int_equal(rc, TLBF_EINVAL);
    assert_non_null(strstr(err.message, "none can be commanded"));
    tlbf_scenario_result_free(&res);
}

/* Trajectory tracking: minimum-jerk references with feed-forward velocity and
 * acceleration (coordinates, and an orientation task) are followed with zero error
 * (e0 = 0, so the closed form is e = 0), and reach the goal. */
static void test_min_jerk_tracking(void **state)
{
    (void)state;
    const char *text =
        SHOULDER_HEAD "\"tasks\": [{\"name\": \"p\", \"type\": \"coordinates\","
                      " \"coordinates\": [\"elv_angle\", \"shoulder_elv\"], \"goal\": [0.8, 1.2],"
                      " \"trajectory\": {\"type\": \"min_jerk\", \"duration\": 0.6}},"
                      " {\"name\": \"forearm\", \"type\": \"orientation\", \"body\": \"radius\", "
                      "\"goal_offset\": [0.2, 0.1, -0.3],"
                      " \"trajectory\": {\"type\": \"min_jerk\", \"duration\": 0.5}},"
                      " {\"name\": \"w\", \"type\": \"coordinates\", \"coordinates\": "
                      "[\"deviation\", \"flexion\"], \"goal\": [0, 0]}],"
                      " \"duration\": 0.8, \"integrator\": {\"accuracy\": 1e-10}}";
    tlbf_scenario_result res;
    tlbf_error err = {0};
    const char *dir = outdir("min_jerk");
    int rc = run_text(text, dir, &res, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    const tlbf_variant_result *r = &res.v[0];
    const double *xe = r->x + (size_t)(r->n_samples - 1) * r->k;
    const task_check checks[5] = {{"elv_angle", 'c', {0.8}, 0.6},
                                  {"shoulder_elv", 'c', {1.2}, 0.6},
                                  {"forearm", 'o', {0.2, 0.1, -0.3}, 0.5},
                                  {"deviation", 'c', {0}, 0},
                                  {"flexion", 'c', {0}, 0}};
    double dev[2];
    closed_form_deviation_from_file(dir, r->variant, checks, 5, dev);
    print_message(
        "min-jerk tracking, from the task file: max |x - x_d| over the run %.3e rad (coordinates), "
        "%.3e rad (orientation); end: elv %.6f shoulder_elv %.6f\n",
        dev[0], dev[1], xe[0], xe[1]);
    assert_near(dev[0], 0.0, 1e-6);
    assert_near(dev[1], 0.0, 1e-6);
    assert_near(xe[0], 0.8, 1e-6);
    assert_near(xe[1], 1.2, 1e-6);
    assert_true(r->final_task_error < 1e-6);
    tlbf_scenario_result_free(&res);
}

/* The chapter's k = 3 task with a posture torque in the null space: N_c^T tau0 must
 * not disturb the task (dynamic consistency), so the closed form still holds. */
static void test_null_space_posture(void **state)
{
    (void)state;
    const char *text = SHOULDER_HEAD
        "\"posture\": {\"kp\": 100, \"kv\": 20}, \"tasks\": [{\"type\": \"coordinates\","
        " \"coordinates\": [\"elv_angle\", \"shoulder_elv\", \"shoulder_rot\"], \"goal\": [0.8, "
        "1.2, -0.4]}],"
        " \"duration\": 0.5, \"integrator\": {\"accuracy\": 1e-10}}";
    tlbf_scenario_result res;
    tlbf_error err = {0};
    const char *dir = outdir("posture");
    int rc = run_text(text, dir, &res, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    const tlbf_variant_result *r = &res.v[0];
    const task_check checks[3] = {{"elv_angle", 'c', {0.8}, 0},
                                  {"shoulder_elv", 'c', {1.2}, 0},
                                  {"shoulder_rot", 'c', {-0.4}, 0}};
    double dev[2];
    closed_form_deviation_from_file(dir, r->variant, checks, 3, dev);
    print_message("k = 3 with posture: max |e - closed form| %.3e rad (task file), max |S_p tau| "
                  "%.1e of %.3g, "
                  "%ld evaluations\n",
                  dev[0], r->max_passive_torque, r->max_torque, r->evaluations);
    assert_int_equal(r->k, 3);
    assert_near(dev[0], 0.0, 1e-6);
    assert_true(r->max_passive_torque <= 1e-12 * fmax(1.0, r->max_torque));
    assert_true(r->max_constraint_error < 1e-9);
    assert_true(r->max_task_accel_error < 1e-7);
    tlbf_scenario_result_free(&res);
}

/* A goal that straightens the elbow: the stack loses rank at the singular arm; the
 * run stops there with the rank message and keeps its rows. */
static void test_singular_configuration_stops(void **state)
{
    (void)state;
    const char *text = SHOULDER_HEAD
        "\"tasks\": ["
        "{\"name\": \"hand\", \"type\": \"station\", \"body\": \"hand\", \"point\": [0, -0.08, 0],"
        " \"goal_offset\": [0.06, 0.10, 0.05]},"
        "{\"name\": \"r\", \"type\": \"coordinates\", \"coordinates\": [\"shoulder_rot\"], "
        "\"goal\": [-0.2]},"
        "{\"name\": \"w\", \"type\": \"coordinates\", \"coordinates\": [\"pro_sup\", "
        "\"deviation\", \"flexion\"],"
        " \"goal\": [0, 0, 0]}], \"duration\": 1.0, \"integrator\": {\"accuracy\": 1e-6}}";
    const char *out = outdir("singular");
    tlbf_scenario_result res;
    tlbf_error err = {0};
    int rc = run_text(text, out, &res, &err);
    print_message("-> %d: %s\n", rc, err.message);
    assert_int_equal(rc, TLBF_EDIVERGED);
    assert_non_null(strstr(err.message, "rank-deficient"));
    assert_true(res.v[0].t_end > 0.1 && res.v[0].t_end < 1.0);
    char p[4400];
    snprintf(p, sizeof p, "%s/default_q.sto", out);
    tlbf_table t;
    assert_int_equal(tlbf_table_read(p, &t, &err), 0);
    int c = tlbf_table_find(&t, "elbow_flexion");
    assert_true(c >= 0);
    print_message("kept %d rows; elbow_flexion %.3f -> %.3f rad at t = %.3f s\n", t.n_rows,
                  t.data[c], t.data[(size_t)(t.n_rows - 1) * t.n_cols + c], t.time[t.n_rows - 1]);
    assert_below(t.data[(size_t)(t.n_rows - 1) * t.n_cols + c], 0.1); /* nearly straight */
    tlbf_table_free(&t);
    tlbf_scenario_result_free(&res);
}

/* The command line: `tlbf simulate SCENARIO.json --out DIR` runs the scenario and
 * writes the files; a bad scenario exits non-zero with "tlbf: error:" and writes
 * nothing. */
static void test_cli_simulate(void **state)
{
    (void)state;
    const char *exe = tlbf_test_exe();
    char cmd[16384], out[4300];
    snprintf(out, sizeof out, "%s/cli_fig7", tlbf_test_tmpdir());
    snprintf(cmd, sizeof cmd, "'%s' simulate '%s' --out '%s' --duration 0.3 --no-plots", exe,
             fig7_path, out);
    char *text = NULL;
    int st = tlbf_test_run(cmd, &text);
    print_message("%s\n-> %d\n%s\n", cmd, st, text ? text : "");
    assert_int_equal(st, 0);
    assert_non_null(text);
    assert_non_null(strstr(text, "constrained"));
    assert_non_null(strstr(text, "simple"));
    free(text);
    assert_true(exists(out, "constrained_q.sto"));
    assert_true(exists(out, "simple_tau.sto"));
    assert_true(exists(out, "summary.json"));
    assert_true(!exists(out, "fig7.svg")); /* --no-plots */
    tlbf_error err = {0};
    char p[8400];
    snprintf(p, sizeof p, "%s/constrained_task.sto", out);
    tlbf_table t;
    assert_int_equal(tlbf_table_read(p, &t, &err), 0);
    assert_near(t.time[t.n_rows - 1], 0.3, 1e-12); /* --duration took effect */
    tlbf_table_free(&t);
    /* a bad scenario: negative gain */
    snprintf(p, sizeof p, "%s/bad_gain.json", tlbf_test_tmpdir());
    FILE *f = fopen(p, "w");
    assert_non_null(f);
    fprintf(f,
            "{\"scenario\": \"bad\", \"model\": \"%s\", \"tasks\": [{\"type\": \"coordinates\","
            " \"coordinates\": [\"elv_angle\"], \"goal\": [0.5], \"kv\": -3}]}\n",
            model_path);
    fclose(f);
    snprintf(out, sizeof out, "%s/cli_bad", tlbf_test_tmpdir());
    snprintf(cmd, sizeof cmd, "'%s' simulate '%s' --out '%s'", exe, p, out);
    st = tlbf_test_run(cmd, &text);
    print_message("%s\n-> %d\n%s\n", cmd, st, text ? text : "");
    assert_int_not_equal(st, 0);
    assert_non_null(text);
    assert_non_null(strstr(text, "tlbf: error:"));
    assert_non_null(strstr(text, "kv"));
    free(text);
    struct stat sb;
    assert_true(stat(out, &sb) != 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fig7_closed_loop),
        cmocka_unit_test(test_fig7_files),
        cmocka_unit_test(test_fig7_torques),
        cmocka_unit_test(test_hand_station_and_orientation),
        cmocka_unit_test(test_zero_order_hold),
        cmocka_unit_test(test_bad_scenarios),
        cmocka_unit_test(test_divergence_keeps_results),
        cmocka_unit_test(test_min_jerk_tracking),
        cmocka_unit_test(test_null_space_posture),
        cmocka_unit_test(test_singular_configuration_stops),
        cmocka_unit_test(test_constraint_force_command),
        cmocka_unit_test(test_cli_simulate),
    };
    int rc = cmocka_run_group_tests(tests, setup, NULL);
    if (fig7_done) {
        tlbf_scenario_result_free(&fig7_res);
        tlbf_scenario_free(&fig7);
    }
    return rc;
}
