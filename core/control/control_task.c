/* control_task.c - task Jacobians on a compiled system (coordinate, station
 * and frame-orientation tasks, and stacks of them) and the evaluation of the
 * control quantities on a tlbf_state. */
#include "tlbf_control.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define IDX(i, j, ld) ((size_t)(i) + (size_t)(j) * (size_t)(ld))

void tlbf_rotation_to_xyz(const double R[9], double a[3])
{
    /* R = Rx(a0) Ry(a1) Rz(a2): r02 = sin a1, r12 = -sin a0 cos a1, r22 = cos a0 cos a1,
     * r01 = -cos a1 sin a2, r00 = cos a1 cos a2 (column-major R[i + 3j]). */
    double s = R[0 + 3 * 2];
    if (s > 1) s = 1;
    if (s < -1) s = -1;
    a[1] = asin(s);
    if (fabs(s) < 1 - 1e-12) {
        a[0] = atan2(-R[1 + 3 * 2], R[2 + 3 * 2]);
        a[2] = atan2(-R[0 + 3 * 1], R[0 + 3 * 0]);
    } else { /* gimbal lock: put everything in a0 */
        a[2] = 0;
        a[0] = atan2(R[2 + 3 * 1], R[1 + 3 * 1]);
    }
}

void tlbf_rotation_error(const double R_d[9], const double R[9], double e[3])
{
    /* E = R_d R^T, then its rotation vector (log map). */
    double E[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double s = 0;
            for (int l = 0; l < 3; ++l)
                s += R_d[i + 3 * l] * R[j + 3 * l];
            E[i + 3 * j] = s;
        }
    double tr = E[0] + E[4] + E[8];
    double c = 0.5 * (tr - 1);
    if (c > 1) c = 1;
    if (c < -1) c = -1;
    double th = acos(c);
    double v[3] = {E[2 + 3 * 1] - E[1 + 3 * 2], E[0 + 3 * 2] - E[2 + 3 * 0],
                   E[1 + 3 * 0] - E[0 + 3 * 1]};
    if (th < 1e-6) {
        /* sin th ~ th: rotation vector ~ vee(E - E^T) / 2 */
        for (int i = 0; i < 3; ++i)
            e[i] = 0.5 * v[i];
        return;
    }
    if (3.14159265358979323846 - th > 1e-4) {
        double f = th / (2 * sin(th));
        for (int i = 0; i < 3; ++i)
            e[i] = f * v[i];
        return;
    }
    /* near pi: axis from the largest diagonal of (E + I) / 2 = n n^T (approximately) */
    int m = 0;
    for (int i = 1; i < 3; ++i)
        if (E[i + 3 * i] > E[m + 3 * m]) m = i;
    double ax[3];
    double d = sqrt(fmax(0.0, 0.5 * (E[m + 3 * m] + 1)));
    for (int i = 0; i < 3; ++i)
        ax[i] = (i == m) ? d : 0.5 * (E[i + 3 * m] + E[m + 3 * i]) / (2 * d);
    double nn = sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]);
    /* sign from the antisymmetric part (sin th small but informative) */
    double sg = ax[0] * v[0] + ax[1] * v[1] + ax[2] * v[2];
    if (sg < 0) nn = -nn;
    for (int i = 0; i < 3; ++i)
        e[i] = th * ax[i] / nn;
}

int tlbf_task_stack_eval(const tlbf_system *sys, tlbf_state *st, const tlbf_task_stack *stack,
                         double *x, double *xdot, double *J, double *Jdot_u, double *R,
                         double *work, tlbf_error *err)
{
    const int n = tlbf_system_n(sys);
    const int k = stack->k;
    /* the slices of TLBF_TASK_WORK_PER_COORD * n: q, u, then a 6 x n Jacobian */
    double *q = work, *u = work + n, *Jt = work + 2 * n;
    tlbf_state_get_q(sys, st, q);
    tlbf_state_get_u(sys, st, u);
    memset(J, 0, (size_t)k * (size_t)n * sizeof(double));
    int row = 0, nrot = 0;
    for (int t = 0; t < stack->n_tasks; ++t) {
        const tlbf_task *tk = &stack->tasks[t];
        int rc = 0;
        switch (tk->type) {
        case TLBF_TASK_COORDINATES:
            for (int i = 0; i < tk->rows; ++i) {
                int c = tk->coords[i];
                x[row + i] = q[c];
                xdot[row + i] = u[c];
                J[IDX(row + i, c, k)] = 1.0;
                Jdot_u[row + i] = 0.0;
            }
            break;
        case TLBF_TASK_STATION: {
            double jb[3];
            rc = tlbf_station_position(sys, st, tk->body, tk->station, x + row, err);
            if (!rc) rc = tlbf_station_jacobian(sys, st, tk->body, tk->station, Jt, jb, err);
            if (rc) break;
            for (int i = 0; i < 3; ++i) {
                double v = 0;
                for (int j = 0; j < n; ++j) {
                    J[IDX(row + i, j, k)] = Jt[IDX(i, j, 3)];
                    v += Jt[IDX(i, j, 3)] * u[j];
                }
                xdot[row + i] = v;
                Jdot_u[row + i] = jb[i];
            }
            break;
        }
        case TLBF_TASK_ORIENTATION: {
            double jb[6];
            tlbf_sb_transform X;
            rc = tlbf_body_pose(sys, st, tk->body, &X, err);
            if (!rc) rc = tlbf_frame_jacobian(sys, st, tk->body, tk->station, Jt, jb, err);
            if (rc) break;
            tlbf_rotation_to_xyz(X.R, x + row);
            if (R) memcpy(R + 9 * nrot, X.R, sizeof X.R);
            ++nrot;
            for (int i = 0; i < 3; ++i) {
                double v = 0;
                for (int j = 0; j < n; ++j) {
                    J[IDX(row + i, j, k)] = Jt[IDX(i, j, 6)];
                    v += Jt[IDX(i, j, 6)] * u[j];
                }
                xdot[row + i] = v;
                Jdot_u[row + i] = jb[i];
            }
            break;
        }
        default:
            return tlbf_error_set(err, TLBF_EINVAL, "task '%s': unknown task type %d", tk->name,
                                  (int)tk->type);
        }
        if (rc) return tlbf_error_prefix(err, "task '%s': ", tk->name);
        row += tk->rows;
    }
    if (row != k)
        return tlbf_error_set(err, TLBF_EINVAL, "task stack: rows add up to %d, stack says k = %d",
                              row, k);
    return TLBF_OK;
}

void tlbf_control_buffers_free(tlbf_control_buffers *b)
{
    if (!b) return;
    free(b->M);
    free(b->b);
    free(b->g);
    free(b->Phi);
    free(b->Phidot_u);
    free(b->J);
    free(b->Jdot_u);
    free(b->x);
    free(b->xdot);
    free(b->R);
    free(b->work);
    memset(b, 0, sizeof *b);
}

int tlbf_control_buffers_alloc(const tlbf_system *sys, const tlbf_task_stack *stack,
                               tlbf_control_buffers *b, tlbf_error *err)
{
    memset(b, 0, sizeof *b);
    b->n = tlbf_system_n(sys);
    b->mc = tlbf_system_nc(sys);
    b->k = stack->k;
    size_t n = (size_t)b->n, mc = (size_t)(b->mc > 0 ? b->mc : 1), k = (size_t)b->k;
    int nrot = 0;
    for (int t = 0; t < stack->n_tasks; ++t)
        nrot += stack->tasks[t].type == TLBF_TASK_ORIENTATION;
    b->M = calloc(n * n, sizeof(double));
    b->b = calloc(n, sizeof(double));
    b->g = calloc(n, sizeof(double));
    b->Phi = calloc(mc * n, sizeof(double));
    b->Phidot_u = calloc(mc, sizeof(double));
    b->J = calloc(k * n, sizeof(double));
    b->Jdot_u = calloc(k, sizeof(double));
    b->x = calloc(k, sizeof(double));
    b->xdot = calloc(k, sizeof(double));
    b->R = calloc(9 * (size_t)(nrot > 0 ? nrot : 1), sizeof(double));
    b->work = calloc(TLBF_TASK_WORK_PER_COORD * n, sizeof(double));
    /* constant Phi: linear (or constant) couplings only, and no ball/free joint (u != qdot) */
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    b->phi_constant = 1;
    for (int j = 0; j < d->n_joints; ++j)
        if (d->joints[j].type == TLBF_JOINT_BALL || d->joints[j].type == TLBF_JOINT_FREE)
            b->phi_constant = 0;
    for (int c = 0; c < d->n_couplings; ++c) {
        const tlbf_coupling_desc *cp = &d->couplings[c];
        if (!cp->active || tlbf_system_coordinate_of_desc(sys, cp->dependent) < 0) continue;
        if (cp->function.type != TLBF_FN_LINEAR && cp->function.type != TLBF_FN_CONSTANT)
            b->phi_constant = 0;
    }
    b->phi_ready = 0;
    if (!b->M || !b->b || !b->g || !b->Phi || !b->Phidot_u || !b->J || !b->Jdot_u || !b->x ||
        !b->xdot || !b->R || !b->work) {
        tlbf_control_buffers_free(b);
        return tlbf_error_set(err, TLBF_ENOMEM, "tlbf_control_buffers_alloc: out of memory");
    }
    return TLBF_OK;
}

int tlbf_control_eval(const tlbf_system *sys, tlbf_state *st, const tlbf_task_stack *stack,
                      tlbf_control_buffers *b, tlbf_control *ctl, tlbf_error *err)
{
    int rc = tlbf_mass_matrix(sys, st, b->M, err);
    if (!rc) rc = tlbf_coriolis(sys, st, b->b, err);
    if (!rc) rc = tlbf_gravity(sys, st, b->g, err);
    if (!rc && b->mc > 0 && !(b->phi_constant && b->phi_ready)) {
        rc = tlbf_constraint_jacobian(sys, st, b->Phi, err);
        if (!rc && b->phi_constant) {
            memset(b->Phidot_u, 0, (size_t)b->mc * sizeof(double));
            b->phi_ready = 1;
        } else if (!rc) {
            rc = tlbf_constraint_bias(sys, st, b->Phidot_u, err);
        }
    }
    if (!rc)
        rc = tlbf_task_stack_eval(sys, st, stack, b->x, b->xdot, b->J, b->Jdot_u, b->R, b->work,
                                  err);
    if (rc) return rc;
    return tlbf_control_compute(ctl, b->M, b->b, b->g, b->Phi, b->Phidot_u, b->J, b->Jdot_u, err);
}
