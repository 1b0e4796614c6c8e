/* system_geometry.c - rigid-transform and rotation helpers of the compiled
 * system (system_internal.h): composing the frames of description joints the
 * way Simbody's mobilizers do, for welds of locked joints and for the poses
 * and Jacobians of kinematic-only bodies. */
#include "system_internal.h"

#include <math.h>
#include <string.h>

const char *tlbf_sys_source_name(const tlbf_model_desc *d)
{
    return d->source && d->source[0] ? d->source : (d->name && d->name[0] ? d->name : "model");
}

void tlbf_sys_mat3_vec(const double A[9], const double x[3], double y[3])
{
    double t[3];
    for (int i = 0; i < 3; ++i)
        t[i] = A[i] * x[0] + A[i + 3] * x[1] + A[i + 6] * x[2];
    memcpy(y, t, sizeof t);
}

void tlbf_sys_identity_transform(tlbf_sb_transform *X)
{
    memset(X, 0, sizeof *X);
    X->R[0] = X->R[4] = X->R[8] = 1.0;
}

/* C = A * B (compose rigid transforms: frame B given in A, A in its parent). */
void tlbf_sys_transform_mul(const tlbf_sb_transform *A, const tlbf_sb_transform *B,
                            tlbf_sb_transform *C)
{
    tlbf_sb_transform T;
    tlbf_mat3_mul(A->R, B->R, T.R);
    tlbf_sys_mat3_vec(A->R, B->p, T.p);
    for (int i = 0; i < 3; ++i)
        T.p[i] += A->p[i];
    *C = T;
}

/* inverse of a rigid transform */
void tlbf_sys_transform_inv(const tlbf_sb_transform *A, tlbf_sb_transform *C)
{
    tlbf_sb_transform T;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            T.R[i + 3 * j] = A->R[j + 3 * i];
    tlbf_sys_mat3_vec(T.R, A->p, T.p);
    for (int i = 0; i < 3; ++i)
        T.p[i] = -T.p[i];
    *C = T;
}

void tlbf_sys_frame_to_transform(const tlbf_frame_desc *f, tlbf_sb_transform *X)
{
    tlbf_rotation_from_xyz(f->rotation_xyz, X->R);
    memcpy(X->p, f->translation, sizeof X->p);
}

/* Rotation by angle a about the unit vector k (Rodrigues), column-major. */
void tlbf_sys_rotation_about(const double k[3], double a, double R[9])
{
    const double c = cos(a), s = sin(a), v = 1.0 - c;
    const double x = k[0], y = k[1], z = k[2];
    R[0] = c + x * x * v;
    R[3] = x * y * v - z * s;
    R[6] = x * z * v + y * s;
    R[1] = y * x * v + z * s;
    R[4] = c + y * y * v;
    R[7] = y * z * v - x * s;
    R[2] = z * x * v - y * s;
    R[5] = z * y * v + x * s;
    R[8] = c + z * z * v;
}

int tlbf_sys_normalize3(const double a[3], double out[3])
{
    double n = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    if (!(n > 1e-12)) return -1;
    for (int i = 0; i < 3; ++i)
        out[i] = a[i] / n;
    return 0;
}

double tlbf_sys_cross_norm(const double a[3], const double b[3])
{
    double c0 = a[1] * b[2] - a[2] * b[1], c1 = a[2] * b[0] - a[0] * b[2],
           c2 = a[0] * b[1] - a[1] * b[0];
    return sqrt(c0 * c0 + c1 * c1 + c2 * c2);
}

/* The mobilizer transform X_FM of a description joint at the description
 * coordinate values qd (all coordinates). CUSTOM follows Simbody's
 * MobilizedBody::FunctionBased, which OpenSim's CustomJoint/SpatialTransform
 * builds: R_FM = R(f0, a0) R(f1, a1) R(f2, a2) (rotations applied in order,
 * each about its axis), p_FM = f3 a3 + f4 a4 + f5 a5 in F. PIN is about z;
 * UNIVERSAL x then y; GIMBAL/BALL body-fixed x-y-z; FREE adds p = q3..q5. */
void tlbf_sys_joint_X_FM(const tlbf_joint_desc *j, const double *qd, tlbf_sb_transform *X)
{
    tlbf_sys_identity_transform(X);
    double R[9];
    const double ex[3] = {1, 0, 0}, ey[3] = {0, 1, 0}, ez[3] = {0, 0, 1};
    const double *unit[3] = {ex, ey, ez};
    switch (j->type) {
    case TLBF_JOINT_WELD:
    case TLBF_JOINT_TYPE_COUNT: break;
    case TLBF_JOINT_PIN: tlbf_sys_rotation_about(ez, qd[j->coords[0]], X->R); break;
    case TLBF_JOINT_UNIVERSAL:
    case TLBF_JOINT_GIMBAL:
    case TLBF_JOINT_BALL:
    case TLBF_JOINT_FREE: {
        int nr = j->type == TLBF_JOINT_UNIVERSAL ? 2 : 3;
        for (int k = 0; k < nr; ++k) {
            tlbf_sys_rotation_about(unit[k], qd[j->coords[k]], R);
            tlbf_mat3_mul(X->R, R, X->R);
        }
        if (j->type == TLBF_JOINT_FREE)
            for (int k = 0; k < 3; ++k)
                X->p[k] = qd[j->coords[3 + k]];
        break;
    }
    case TLBF_JOINT_CUSTOM: {
        double val[6];
        for (int a = 0; a < 6; ++a) {
            const tlbf_axis_desc *ax = &j->axes[a];
            double x[6];
            for (int k = 0; k < ax->n_coords; ++k)
                x[k] = qd[ax->coords[k]];
            val[a] = ax->function.type == TLBF_FN_CONSTANT && ax->function.c == NULL
                ? 0.0
                : tlbf_function_value(&ax->function, x);
        }
        for (int a = 0; a < 3; ++a) {
            double k[3];
            if (val[a] == 0.0 || tlbf_sys_normalize3(j->axes[a].axis, k)) continue;
            tlbf_sys_rotation_about(k, val[a], R);
            tlbf_mat3_mul(X->R, R, X->R);
        }
        for (int a = 3; a < 6; ++a) {
            double k[3];
            if (val[a] == 0.0 || tlbf_sys_normalize3(j->axes[a].axis, k)) continue;
            for (int i = 0; i < 3; ++i)
                X->p[i] += val[a] * k[i];
        }
        break;
    }
    }
}
