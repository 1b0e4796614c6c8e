/* scenario_law.c - the control law of a scenario run at a state
 * (docs/control.md): desired values from the goals and trajectories, the
 * task errors (rotation vectors for orientation tasks), f*, the null-space
 * posture torque and tlbf_control_law. Allocation-free: it runs at every
 * dynamics evaluation. */
#include "scenario_internal.h"

#include <cblas.h>
#include <math.h>
#include <string.h>

double tlbf_second_order_response(double kp, double kv, double e0, double e0dot, double t)
{
    double disc = kv * kv - 4 * kp;
    double scale = fmax(kv * kv, 4 * kp);
    if (fabs(disc) <= 1e-12 * scale) { /* critically damped (also kp = kv = 0) */
        double w = 0.5 * kv;
        return (e0 + (e0dot + w * e0) * t) * exp(-w * t);
    }
    if (disc > 0) { /* over-damped */
        double sq = sqrt(disc);
        double r1 = 0.5 * (-kv + sq), r2 = 0.5 * (-kv - sq);
        double A = (e0dot - r2 * e0) / (r1 - r2);
        return A * exp(r1 * t) + (e0 - A) * exp(r2 * t);
    }
    double s = -0.5 * kv, w = 0.5 * sqrt(-disc); /* under-damped */
    return exp(s * t) * (e0 * cos(w * t) + (e0dot - s * e0) / w * sin(w * t));
}

/* Rodrigues: R = exp([v]x) */
void tlbf_scn_rot_exp(const double v[3], double R[9])
{
    double th = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    double a = th < 1e-8 ? 1 - th * th / 6 : sin(th) / th;
    double b = th < 1e-8 ? 0.5 - th * th / 24 : (1 - cos(th)) / (th * th);
    double K[9] = {0, v[2], -v[1], -v[2], 0, v[0], v[1], -v[0], 0}; /* column-major [v]x */
    double K2[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double s = 0;
            for (int l = 0; l < 3; ++l)
                s += K[i + 3 * l] * K[l + 3 * j];
            K2[i + 3 * j] = s;
        }
    for (int i = 0; i < 9; ++i)
        R[i] = a * K[i] + b * K2[i];
    R[0] += 1;
    R[4] += 1;
    R[8] += 1;
}

/* Desired values at time t (rows), and for orientation tasks R_d. */
static void desired(scenario_run *r, double t, double *Rd_all)
{
    const tlbf_scenario *sc = r->sc;
    int row = 0;
    for (int ti = 0; ti < sc->n_tasks; ++ti) {
        const tlbf_scenario_task *tk = &sc->tasks[ti];
        double s = 1, sd = 0, sdd = 0;
        if (tk->trajectory == TLBF_TRAJ_MIN_JERK) {
            double T = tk->trajectory_duration, a = t / T;
            if (a < 1) {
                s = a * a * a * (10 - 15 * a + 6 * a * a);
                sd = 30 * a * a * (1 - a) * (1 - a) / T;
                sdd = 60 * a * (1 - 3 * a + 2 * a * a) / (T * T);
            }
        }
        if (tk->type == TLBF_TASK_ORIENTATION) {
            int ri = r->rot_of_task[ti];
            const double *th = r->theta + 3 * ri;
            double v[3] = {s * th[0], s * th[1], s * th[2]}, E[9];
            tlbf_scn_rot_exp(v, E);
            tlbf_mat3_mul(E, r->R0 + 9 * ri, Rd_all + 9 * ri);
            for (int i = 0; i < 3; ++i) {
                r->xd[row + i] = NAN; /* filled with the desired angles below */
                r->xd_dot[row + i] = sd * th[i];
                r->xd_ddot[row + i] = sdd * th[i];
            }
            tlbf_rotation_to_xyz(Rd_all + 9 * ri, r->xd + row);
        } else {
            for (int i = 0; i < tk->rows; ++i) {
                double d = r->goal[row + i] - r->x0[row + i];
                r->xd[row + i] = r->x0[row + i] + s * d;
                r->xd_dot[row + i] = sd * d;
                r->xd_ddot[row + i] = sdd * d;
            }
        }
        row += tk->rows;
    }
}

/* The control law on state st (tlbf_control_eval, errors, f*, tau0, law). */
int tlbf_scn_control_at(scenario_run *r, tlbf_state *st, tlbf_error *err)
{
    const tlbf_system *sys = r->sys;
    int rc = tlbf_control_eval(sys, st, &r->stack, &r->buf, r->ctl, err);
    if (rc) return rc;
    double t = tlbf_state_get_time(sys, st);
    double Rd[9 * TLBF_SCENARIO_MAX_ORIENTATION_TASKS];
    desired(r, t, Rd);
    int row = 0;
    for (int ti = 0; ti < r->sc->n_tasks; ++ti) {
        const tlbf_scenario_task *tk = &r->sc->tasks[ti];
        if (tk->type == TLBF_TASK_ORIENTATION) {
            int ri = r->rot_of_task[ti];
            tlbf_rotation_error(Rd + 9 * ri, r->buf.R + 9 * ri, r->e + row);
        } else {
            for (int i = 0; i < tk->rows; ++i)
                r->e[row + i] = r->xd[row + i] - r->buf.x[row + i];
        }
        for (int i = 0; i < tk->rows; ++i)
            r->edot[row + i] = r->xd_dot[row + i] - r->buf.xdot[row + i];
        row += tk->rows;
    }
    tlbf_control_fstar(r->k, r->kp, r->kv, r->e, r->edot, r->xd_ddot, r->fstar);
    const double *tau0 = NULL;
    if (r->sc->posture_kp > 0 || r->sc->posture_kv > 0) {
        tlbf_state_get_q(sys, st, r->q);
        tlbf_state_get_u(sys, st, r->u);
        /* a joint-space acceleration, mass-weighted: tau0 = M (-kp (q - q0) - kv u), so every
         * null-space mode sees the same stiffness per inertia (raw joint gains on the
         * 1e-4 kg m^2 hand make the null-space dynamics stiff and unstable) */
        for (int i = 0; i < r->n; ++i)
            r->udot[i] = -r->sc->posture_kp * (r->q[i] - r->q0[i]) - r->sc->posture_kv * r->u[i];
        cblas_dsymv(CblasColMajor, CblasLower, r->n, 1.0, r->buf.M, r->n, r->udot, 1, 0.0, r->tau0,
                    1);
        tau0 = r->tau0;
    }
    if (r->lambda_d) /* rows without a command: nu_d = 0 there */
        for (int j = 0; j < r->mc; ++j)
            if (!r->lambda_d_set[j]) r->lambda_d[j] = r->ctl->alpha[j] + r->ctl->rho[j];
    rc = tlbf_control_law(r->ctl, r->fstar, tau0, r->lambda_d, NULL, NULL, err);
    if (!rc && r->mus) rc = tlbf_scn_muscles_law(r, st, err); /* replaces tau and lambda */
    if (rc) return rc;
    r->n_control++;
    const double *tau = r->ctl->tau;
    for (int i = 0; i < r->n; ++i)
        if (fabs(tau[i]) > r->max_tau) r->max_tau = fabs(tau[i]);
    for (int a = 0; a < r->np; ++a)
        if (fabs(tau[r->pidx[a]]) > r->max_passive) r->max_passive = fabs(tau[r->pidx[a]]);
    return 0;
}
