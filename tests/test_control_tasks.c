/* test_control_tasks.c - the task layer (core/control/control_task.c) on the shipped
 * shoulder: rotation helpers against closed forms; station and orientation
 * Jacobians and their biases against central finite differences of the
 * positions and rotations the system reports; and the control law on the real
 * model against Simbody's own constrained forward dynamics (a second solver):
 * J udot + Jdot u = f*, Simbody's multipliers = the law's lambda, S_p tau = 0. */
#include "tlbf_test_util.h"

#include "tlbf_control.h"
#include "tlbf_dynamics.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static unsigned long long rs = 0x9E3779B97F4A7C15ULL;
static double urand(void)
{
    rs ^= rs >> 12;
    rs ^= rs << 25;
    rs ^= rs >> 27;
    return (double)((rs * 2685821657736338717ULL) >> 11) / 9007199254740992.0 * 2.0 - 1.0;
}

static void rexp(const double v[3], double R[9])
{
    double th = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    double n[3] = {v[0] / th, v[1] / th, v[2] / th}, c = cos(th), s = sin(th);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double K = 0;
            if (i != j) {
                int k = 3 - i - j;
                double sg = ((i + 1) % 3 == j) ? -1.0 : 1.0; /* [n]x(i,j) = -eps_ijk n_k */
                K = sg * n[k];
            }
            R[i + 3 * j] = (i == j ? c : 0) + (1 - c) * n[i] * n[j] + s * K;
        }
}

static void mul3(const double A[9], const double B[9], double C[9])
{
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double s = 0;
            for (int l = 0; l < 3; ++l)
                s += A[i + 3 * l] * B[l + 3 * j];
            C[i + 3 * j] = s;
        }
}

static void test_rotations(void **state)
{
    (void)state;
    double worst_xyz = 0, worst_err = 0, worst_R = 0;
    for (int t = 0; t < 200; ++t) {
        double a[3] = {3 * urand(), 1.5 * urand(), 3 * urand()}, R[9], b[3];
        tlbf_rotation_from_xyz(a, R);
        /* X-Y-Z body-fixed: R = Rx(a0) Ry(a1) Rz(a2), built here from axis rotations */
        double ax[3] = {a[0], 0, 0}, ay[3] = {0, a[1], 0}, az[3] = {0, 0, a[2]};
        double Rx[9], Ry[9], Rz[9], Rxy[9], Rref[9];
        rexp(ax, Rx);
        rexp(ay, Ry);
        rexp(az, Rz);
        mul3(Rx, Ry, Rxy);
        mul3(Rxy, Rz, Rref);
        for (int i = 0; i < 9; ++i)
            worst_R = fmax(worst_R, fabs(R[i] - Rref[i]));
        tlbf_rotation_to_xyz(R, b);
        for (int i = 0; i < 3; ++i)
            worst_xyz = fmax(worst_xyz, fabs(a[i] - b[i]));
        /* R_d = exp(v) R: the error is v, for angles up to just below pi */
        double v[3] = {urand(), urand(), urand()},
               nv = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        double ang = (t % 4 == 0) ? 3.14159 : 3.1 * fabs(urand()) + 1e-9;
        if (t % 7 == 0) ang = 1e-7;
        for (int i = 0; i < 3; ++i)
            v[i] *= ang / nv;
        double E[9], Rd[9], e[3];
        rexp(v, E);
        mul3(E, R, Rd);
        tlbf_rotation_error(Rd, R, e);
        for (int i = 0; i < 3; ++i)
            worst_err = fmax(worst_err, fabs(e[i] - v[i]));
    }
    print_message(
        "xyz angles vs Rx Ry Rz %.2e, round trip %.2e rad, rotation error vs axis-angle %.2e rad\n",
        worst_R, worst_xyz, worst_err);
    assert_below(worst_R, 1e-14);
    assert_below(worst_xyz, 1e-12);
    assert_below(worst_err, 1e-6); /* near pi the axis comes from the diagonal */
}

typedef struct shoulder {
    tlbf_model_desc d;
    tlbf_system *sys;
    tlbf_state *st;
    int n, mc;
} shoulder;

static void load(shoulder *s, const char *variant)
{
    tlbf_error err = {0};
    tlbf_notes notes = {0};
    const char *path = tlbf_test_source("models/shoulder_desapio13.json");
    int rc = tlbf_model_read(path, variant, NULL, &s->d, &notes, &err);
    tlbf_notes_free(&notes);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    assert_int_equal(tlbf_system_build(&s->d, &s->sys, &err), 0);
    assert_int_equal(tlbf_state_create(s->sys, &s->st, &err), 0);
    s->n = tlbf_system_n(s->sys);
    s->mc = tlbf_system_nc(s->sys);
}

static void unload(shoulder *s)
{
    tlbf_state_free(s->st);
    tlbf_system_free(s->sys);
    tlbf_model_desc_free(&s->d);
}

/* a mid-range configuration with speeds; dependent coordinates assembled */
static void set_state(shoulder *s, double *q, double *u)
{
    tlbf_error err = {0};
    tlbf_state_get_q(s->sys, s->st, q);
    const char *names[7] = {"elv_angle", "shoulder_elv", "shoulder_rot", "elbow_flexion",
                            "pro_sup",   "deviation",    "flexion"};
    const double qv[7] = {0.5, 0.9, -0.3, 0.8, 0.4, 0.1, -0.3},
                 uv[7] = {1.1, -0.7, 0.9, 1.5, -1.2, 0.6, 0.8};
    memset(u, 0, sizeof(double) * (size_t)s->n);
    for (int i = 0; i < 7; ++i) {
        int c = tlbf_system_find_coordinate(s->sys, names[i]);
        assert_true(c >= 0);
        q[c] = qv[i];
        u[c] = uv[i];
    }
    assert_int_equal(tlbf_state_set_q(s->sys, s->st, q, &err), 0);
    assert_int_equal(tlbf_state_set_u(s->sys, s->st, u, &err), 0);
    assert_int_equal(tlbf_state_assemble(s->sys, s->st, &err), 0);
    tlbf_state_get_q(s->sys, s->st, q);
    tlbf_state_get_u(s->sys, s->st, u);
}

/* x and R of the stack at q (velocity-free quantities) */
static void eval_at(shoulder *s, const tlbf_task_stack *stk, const double *q, const double *u,
                    double *x, double *R, double *J, double *Jd)
{
    tlbf_error err = {0};
    int n = s->n, k = stk->k;
    double *xd = calloc((size_t)k, sizeof(double)), *work = calloc(8 * (size_t)n, sizeof(double));
    double *Jt = J ? J : calloc((size_t)k * n, sizeof(double)),
           *Jdt = Jd ? Jd : calloc((size_t)k, sizeof(double));
    assert_int_equal(tlbf_state_set_q(s->sys, s->st, q, &err), 0);
    assert_int_equal(tlbf_state_set_u(s->sys, s->st, u, &err), 0);
    int rc = tlbf_task_stack_eval(s->sys, s->st, stk, x, xd, Jt, Jdt, R, work, &err);
    if (rc) print_message("%s\n", err.message);
    assert_int_equal(rc, 0);
    free(xd);
    free(work);
    if (!J) free(Jt);
    if (!Jd) free(Jdt);
}

static void test_task_jacobians(void **state)
{
    (void)state;
    shoulder s;
    load(&s, "constrained");
    int n = s.n;
    int hand = tlbf_model_find_body(&s.d, "hand"), hum = tlbf_model_find_body(&s.d, "humerus");
    assert_true(hand > 0 && hum > 0);
    tlbf_task tasks[3] = {
        {TLBF_TASK_STATION, "hand", 3, {0}, hand, {0.01, -0.08, 0.02}},
        {TLBF_TASK_ORIENTATION, "humerus", 3, {0}, hum, {0, 0, 0}},
        {TLBF_TASK_COORDINATES, "gh", 2, {0}, 0, {0, 0, 0}},
    };
    tasks[2].coords[0] = tlbf_system_find_coordinate(s.sys, "shoulder_elv");
    tasks[2].coords[1] = tlbf_system_find_coordinate(s.sys, "shoulder_rot");
    tlbf_task_stack stk = {3, tasks, 8};
    const int k = 8;
    double *q = calloc((size_t)n, sizeof(double)), *u = calloc((size_t)n, sizeof(double));
    double *qp = calloc((size_t)n, sizeof(double)), *qm = calloc((size_t)n, sizeof(double));
    double *zero = calloc((size_t)n, sizeof(double));
    double *J = calloc((size_t)k * n, sizeof(double)), *Jp = calloc((size_t)k * n, sizeof(double));
    double *Jm = calloc((size_t)k * n, sizeof(double));
    double Jd[8], x[8], xp[8], xm[8], R[9], Rp[9], Rm[9];
    set_state(&s, q, u);
    eval_at(&s, &stk, q, u, x, R, J, Jd);
    /* J u against central differences of x along u (the full system's coordinates,
     * constraint-consistent or not: J is the Jacobian of x(q)) */
    const double h = 1e-6;
    for (int i = 0; i < n; ++i) {
        qp[i] = q[i] + h * u[i];
        qm[i] = q[i] - h * u[i];
    }
    eval_at(&s, &stk, qp, zero, xp, Rp, Jp, NULL);
    eval_at(&s, &stk, qm, zero, xm, Rm, Jm, NULL);
    double ej = 0, ew = 0, ejd = 0, ec = 0;
    for (int i = 0; i < 3; ++i) {
        double ju = 0;
        for (int j = 0; j < n; ++j)
            ju += J[i + (size_t)k * j] * u[j];
        ej = fmax(ej, fabs(ju - (xp[i] - xm[i]) / (2 * h)));
    }
    /* angular velocity: Rp Rm^T = exp(2 h [w]) */
    double RmT[9], D[9], w[3];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            RmT[i + 3 * j] = Rm[j + 3 * i];
    mul3(Rp, RmT, D);
    double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    tlbf_rotation_error(D, I3, w);
    for (int i = 0; i < 3; ++i) {
        double ju = 0;
        for (int j = 0; j < n; ++j)
            ju += J[3 + i + (size_t)k * j] * u[j];
        ew = fmax(ew, fabs(ju - w[i] / (2 * h)));
    }
    /* Jdot u = d/dt (J) u = (J(q + h u) - J(q - h u)) u / 2h  (u = qdot for these joints) */
    for (int i = 0; i < k; ++i) {
        double dj = 0;
        for (int j = 0; j < n; ++j)
            dj += (Jp[i + (size_t)k * j] - Jm[i + (size_t)k * j]) * u[j];
        ejd = fmax(ejd, fabs(Jd[i] - dj / (2 * h)));
    }
    for (int i = 0; i < 2; ++i)
        ec = fmax(ec, fabs(x[6 + i] - q[tasks[2].coords[i]]));
    print_message(
        "station J u vs FD %.2e m/s, orientation J u vs FD %.2e rad/s, Jdot u vs FD %.2e, "
        "coordinate rows %.1e\n",
        ej, ew, ejd, ec);
    assert_below(ej, 1e-8);
    assert_below(ew, 1e-8);
    assert_below(ejd, 1e-7);
    assert_true(ec == 0);
    free(q);
    free(u);
    free(qp);
    free(qm);
    free(zero);
    free(J);
    free(Jp);
    free(Jm);
    unload(&s);
}

/* The law on the real shoulder through Simbody's forward dynamics. */
static void test_law_against_simbody(void **state)
{
    (void)state;
    const char *variants[2] = {"constrained", "simple"};
    for (int v = 0; v < 2; ++v) {
        shoulder s;
        load(&s, variants[v]);
        int n = s.n, mc = s.mc;
        int hand = tlbf_model_find_body(&s.d, "hand");
        tlbf_task tasks[2] = {{TLBF_TASK_STATION, "hand", 3, {0}, hand, {0, -0.08, 0}},
                              {TLBF_TASK_COORDINATES, "rot", 1, {0}, 0, {0, 0, 0}}};
        tasks[1].coords[0] = tlbf_system_find_coordinate(s.sys, "shoulder_rot");
        tlbf_task_stack stk = {2, tasks, 4};
        double *q = calloc((size_t)n, sizeof(double)), *u = calloc((size_t)n, sizeof(double));
        set_state(&s, q, u);
        tlbf_error err = {0};
        tlbf_control *ctl = NULL;
        tlbf_control_buffers buf;
        assert_int_equal(tlbf_control_alloc(n, mc, 4, &ctl, &err), 0);
        const char *pn[6] = {"sternoclavicular_r2",  "sternoclavicular_r3",  "acromioclavicular_r1",
                             "acromioclavicular_r2", "acromioclavicular_r3", "shoulder1_r2"};
        int pidx[6], np = 0;
        for (int i = 0; i < 6; ++i) {
            int c = tlbf_system_find_coordinate(s.sys, pn[i]);
            if (c >= 0) pidx[np++] = c;
        }
        assert_int_equal(np, mc);
        assert_int_equal(tlbf_control_set_passive(ctl, np, pidx, &err), 0);
        assert_int_equal(tlbf_control_buffers_alloc(s.sys, &stk, &buf, &err), 0);
        buf.phi_constant = 0; /* query Phi and Phidot u like a general model */
        assert_int_equal(tlbf_control_eval(s.sys, s.st, &stk, &buf, ctl, &err), 0);
        /* S_p Phi^T = I for the shoulder (MATH 5.3) */
        double spp = 0;
        for (int a = 0; a < np; ++a)
            for (int j = 0; j < mc; ++j)
                spp = fmax(spp, fabs(buf.Phi[j + (size_t)mc * pidx[a]] - (a == j ? 1.0 : 0.0)));
        double fstar[4] = {0.7, -1.3, 2.1, -4.0};
        double *tau = calloc((size_t)n, sizeof(double)), *udot = calloc((size_t)n, sizeof(double));
        double lam[8], lsb[8];
        assert_int_equal(tlbf_control_law(ctl, fstar, NULL, NULL, tau, lam, &err), 0);
        assert_int_equal(tlbf_forward_dynamics(s.sys, s.st, tau, udot, lsb, &err), 0);
        double ea = 0, el = 0, sp = 0, tm = 0;
        for (int i = 0; i < 4; ++i) {
            double a = buf.Jdot_u[i];
            for (int j = 0; j < n; ++j)
                a += buf.J[i + (size_t)4 * j] * udot[j];
            ea = fmax(ea, fabs(a - fstar[i]));
        }
        for (int j = 0; j < mc; ++j)
            el = fmax(el, fabs(lam[j] - lsb[j]));
        for (int a = 0; a < np; ++a)
            sp = fmax(sp, fabs(tau[pidx[a]]));
        for (int i = 0; i < n; ++i)
            tm = fmax(tm, fabs(tau[i]));
        print_message("%s: S_p Phi^T - I %.1e; Simbody forward dynamics with the law's tau: "
                      "|J udot + Jdot u - f*| %.2e, |lambda_simbody - lambda_law| %.2e, |S_p tau| "
                      "%.1e of %.3g\n",
                      variants[v], spp, ea, el, sp, tm);
        assert_below(spp, 1e-14);
        assert_below(ea, 1e-9);
        assert_below(el, 1e-9 * fmax(1.0, tm));
        assert_true(sp <= 1e-13 * fmax(1.0, tm));
        free(q);
        free(u);
        free(tau);
        free(udot);
        tlbf_control_buffers_free(&buf);
        tlbf_control_free(ctl);
        unload(&s);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rotations),
        cmocka_unit_test(test_task_jacobians),
        cmocka_unit_test(test_law_against_simbody),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
