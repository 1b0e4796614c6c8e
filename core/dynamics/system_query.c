/* system_query.c - the dynamics and kinematics queries of a compiled system
 * (tlbf_dynamics.h): mass matrix, bias forces, constraints, forward and
 * inverse dynamics through the bridge, permuted to the system order; poses,
 * station positions and Jacobians, including those of kinematic-only bodies
 * (docs/system.md), which are composed here from their joints. */
#include "system_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------------ queries */

/* out[i] = in_sb[p[i]] for a vector */
static void vec_from_sb(const tlbf_system *sys, const double *in_sb, double *out)
{
    for (int i = 0; i < sys->n; ++i)
        out[i] = in_sb[sys->sys_to_sb[i]];
}

/* columns of a rows x n bridge matrix to system order */
static void cols_from_sb(const tlbf_system *sys, int rows, const double *in_sb, double *out)
{
    for (int i = 0; i < sys->n; ++i)
        memcpy(out + (size_t)i * rows, in_sb + (size_t)sys->sys_to_sb[i] * rows,
               (size_t)rows * sizeof *out);
}

int tlbf_mass_matrix(const tlbf_system *sys, tlbf_state *st, double *M, tlbf_error *err)
{
    int n = sys->n;
    double *Ms = st->scratch.matrix;
    int rc = tlbf_sb_mass_matrix(sys->sb, st->sb, Ms, err);
    if (rc) return rc;
    for (int j = 0; j < n; ++j) {
        const double *col = Ms + (size_t)sys->sys_to_sb[j] * n;
        for (int i = 0; i < n; ++i)
            M[i + (size_t)j * n] = col[sys->sys_to_sb[i]];
    }
    return 0;
}

int tlbf_coriolis(const tlbf_system *sys, tlbf_state *st, double *b, tlbf_error *err)
{
    int rc = tlbf_sb_coriolis(sys->sb, st->sb, st->scratch.vec_b, err);
    if (!rc) vec_from_sb(sys, st->scratch.vec_b, b);
    return rc;
}

int tlbf_gravity(const tlbf_system *sys, tlbf_state *st, double *g, tlbf_error *err)
{
    int rc = tlbf_sb_gravity(sys->sb, st->sb, st->scratch.vec_b, err);
    if (!rc) vec_from_sb(sys, st->scratch.vec_b, g);
    return rc;
}

int tlbf_constraint_errors(const tlbf_system *sys, tlbf_state *st, double *phi, tlbf_error *err)
{
    return sys->nc ? tlbf_sb_constraint_errors(sys->sb, st->sb, phi, err) : 0;
}

int tlbf_constraint_jacobian(const tlbf_system *sys, tlbf_state *st, double *Phi, tlbf_error *err)
{
    if (!sys->nc) return 0;
    double *P = st->scratch.matrix;
    int rc = tlbf_sb_constraint_jacobian(sys->sb, st->sb, P, err);
    if (!rc) cols_from_sb(sys, sys->nc, P, Phi);
    return rc;
}

int tlbf_constraint_bias(const tlbf_system *sys, tlbf_state *st, double *Phidot_u, tlbf_error *err)
{
    return sys->nc ? tlbf_sb_constraint_bias(sys->sb, st->sb, Phidot_u, err) : 0;
}

int tlbf_forward_dynamics(const tlbf_system *sys, tlbf_state *st, const double *tau, double *udot,
                          double *lambda, tlbf_error *err)
{
    int n = sys->n;
    double *ts = st->scratch.vec_a, *us = st->scratch.vec_b;
    for (int i = 0; i < n; ++i)
        ts[sys->sys_to_sb[i]] = tau ? tau[i] : 0.0;
    int rc = tlbf_sb_forward_dynamics(sys->sb, st->sb, ts, udot ? us : NULL,
                                      sys->nc ? lambda : NULL, err);
    if (!rc && udot) vec_from_sb(sys, us, udot);
    return rc;
}

int tlbf_inverse_dynamics(const tlbf_system *sys, tlbf_state *st, const double *udot, double *tau,
                          tlbf_error *err)
{
    int n = sys->n;
    double *as = st->scratch.vec_a, *ts = st->scratch.vec_b;
    for (int i = 0; i < n; ++i)
        as[sys->sys_to_sb[i]] = udot[i];
    int rc = tlbf_sb_inverse_dynamics(sys->sb, st->sb, as, ts, err);
    if (!rc) vec_from_sb(sys, ts, tau);
    return rc;
}

static int check_body(const tlbf_system *sys, int body, const char *what, int allow_kinematic,
                      tlbf_error *err)
{
    if (body < 0 || body >= sys->desc.n_bodies)
        return tlbf_error_set(err, TLBF_EINVAL, "%s: body index %d out of range (model has %d)",
                              what, body, sys->desc.n_bodies);
    if (!allow_kinematic && sys->body_to_sb[body] < 0)
        return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                              "%s: body '%s' is kinematic-only (a massless body moved by "
                              "couplings, left out of the dynamics): it has no Jacobian here",
                              what, sys->desc.bodies[body].name);
    return 0;
}

/* The six axes of a description joint as (direction in F, value, partial
 * derivatives with respect to description coordinates): custom joints from
 * their functions, the others as identity functions of their coordinates
 * (PIN z; UNIVERSAL x, y; GIMBAL/BALL x, y, z; FREE adds translations). */
typedef tlbf_sys_axis axis_eval;

void tlbf_sys_joint_axes(const tlbf_joint_desc *j, const double *qd, tlbf_sys_axis ax[6])
{
    memset(ax, 0, 6 * sizeof *ax);
    for (int a = 0; a < 6; ++a)
        ax[a].dir[a % 3] = 1.0;
    if (j->type == TLBF_JOINT_CUSTOM) {
        for (int a = 0; a < 6; ++a) {
            const tlbf_axis_desc *da = &j->axes[a];
            double k[3];
            if (!tlbf_sys_normalize3(da->axis, k)) memcpy(ax[a].dir, k, sizeof k);
            if (da->function.type == TLBF_FN_CONSTANT && !da->function.c) continue;
            double x[6];
            for (int m = 0; m < da->n_coords; ++m)
                x[m] = qd[da->coords[m]];
            ax[a].value = tlbf_function_value(&da->function, x);
            ax[a].n = da->n_coords;
            for (int m = 0; m < da->n_coords; ++m) {
                ax[a].coord[m] = da->coords[m];
                ax[a].dvalue[m] = tlbf_function_derivative(&da->function, x, 1, &m);
            }
        }
        return;
    }
    int slots[6], ns = 0;
    switch (j->type) {
    case TLBF_JOINT_PIN: slots[ns++] = 2; break;
    case TLBF_JOINT_UNIVERSAL: slots[ns++] = 0, slots[ns++] = 1; break;
    case TLBF_JOINT_GIMBAL:
    case TLBF_JOINT_BALL: slots[ns++] = 0, slots[ns++] = 1, slots[ns++] = 2; break;
    case TLBF_JOINT_FREE:
        for (int a = 0; a < 6; ++a)
            slots[ns++] = a;
        break;
    default: break;
    }
    for (int k = 0; k < ns && k < j->n_coords; ++k) {
        axis_eval *e = &ax[slots[k]];
        e->value = qd[j->coords[k]];
        e->n = 1;
        e->coord[0] = j->coords[k];
        e->dvalue[0] = 1.0;
    }
}

/* st->D = d q_desc / d q_sys (n_coords x n, column-major): unit rows for
 * system coordinates (coupled or not), zero for locked ones, the chain rule
 * through the couplings for kinematic-only ones (st->qd must be filled). */
void tlbf_sys_fill_D(const tlbf_system *sys, tlbf_state *st)
{
    const tlbf_model_desc *d = &sys->desc;
    int nd = d->n_coords, n = sys->n;
    memset(st->D, 0, (size_t)nd * n * sizeof *st->D);
    for (int i = 0; i < n; ++i)
        st->D[sys->sys_to_desc[i] + (size_t)nd * i] = 1.0;
    for (int k = 0; k < sys->n_assemble; ++k) {
        const tlbf_coupling_desc *cp = &d->couplings[sys->assemble_order[k]];
        /* a system coordinate is its own column (tree Jacobians treat every u
         * as independent), even when a coupling constrains it */
        if (sys->coord_kind[cp->dependent] != COORD_KINEMATIC) continue;
        double x[6];
        for (int a = 0; a < cp->n_independent; ++a)
            x[a] = st->qd[cp->independent[a]];
        for (int i = 0; i < n; ++i)
            st->D[cp->dependent + (size_t)nd * i] = 0.0;
        for (int a = 0; a < cp->n_independent; ++a) {
            double df = tlbf_function_derivative(&cp->function, x, 1, &a);
            for (int i = 0; i < n; ++i)
                st->D[cp->dependent + (size_t)nd * i] +=
                    df * st->D[cp->independent[a] + (size_t)nd * i];
        }
    }
}

/* Frame Jacobian (6 x n, angular rows first, system order) of a station on a
 * kinematic-only body: the first dynamic ancestor's frame Jacobian at the
 * coinciding point, plus each kinematic joint's contribution
 * Omega = R_GF w, V = R_GF pdot + Omega x (p - o_M), where
 * w = sum_a w_a df_a/dq (w_1 = a1, w_2 = R1 a2, w_3 = R1 R2 a3: Simbody's
 * R_FM = R1 R2 R3) and pdot = sum_a a_a df_a/dq (a = 4..6). */
static int kinematic_frame_jacobian(const tlbf_system *sys, tlbf_state *st, int body,
                                    const double station[3], double *J, tlbf_error *err)
{
    const tlbf_model_desc *d = &sys->desc;
    int n = sys->n, nd = d->n_coords;
    int chain[TLBF_SYS_MAX_KINEMATIC_CHAIN], nch = 0;
    for (int b = body; b > 0 && sys->body_to_sb[b] < 0; b = d->joints[sys->body_joint[b]].parent) {
        if (nch == TLBF_SYS_MAX_KINEMATIC_CHAIN)
            return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                                  "body '%s': more than %d nested kinematic-only bodies",
                                  d->bodies[body].name, TLBF_SYS_MAX_KINEMATIC_CHAIN);
        chain[nch++] = b;
    }
    int anc = d->joints[sys->body_joint[chain[nch - 1]]].parent;
    tlbf_sys_fill_desc(sys, st, 0);
    tlbf_sys_fill_D(sys, st);
    /* poses down the chain: F_l and M_l frames in ground */
    tlbf_sb_transform XA, X, XF[TLBF_SYS_MAX_KINEMATIC_CHAIN], XM[TLBF_SYS_MAX_KINEMATIC_CHAIN];
    int rc = tlbf_sb_body_pose(sys->sb, st->sb, sys->body_to_sb[anc], &XA, err);
    if (rc) return rc;
    X = XA;
    for (int l = nch - 1; l >= 0; --l) {
        const tlbf_joint_desc *j = &d->joints[sys->body_joint[chain[l]]];
        tlbf_sb_transform T, XMB;
        tlbf_sys_frame_to_transform(&j->in_parent, &T);
        tlbf_sys_transform_mul(&X, &T, &XF[l]);
        tlbf_sys_joint_X_FM(j, st->qd, &T);
        tlbf_sys_transform_mul(&XF[l], &T, &XM[l]);
        tlbf_sys_frame_to_transform(&j->in_child, &T);
        tlbf_sys_transform_inv(&T, &XMB);
        tlbf_sys_transform_mul(&XM[l], &XMB, &X);
    }
    double pG[3], sA[3], r[3];
    tlbf_sys_mat3_vec(X.R, station, pG);
    for (int k = 0; k < 3; ++k)
        pG[k] += X.p[k];
    for (int k = 0; k < 3; ++k)
        r[k] = pG[k] - XA.p[k];
    for (int k = 0; k < 3; ++k) /* sA = R_GA^T (pG - p_GA) */
        sA[k] = XA.R[3 * k] * r[0] + XA.R[3 * k + 1] * r[1] + XA.R[3 * k + 2] * r[2];
    double *Js = st->scratch.matrix;
    rc = tlbf_sb_frame_jacobian(sys->sb, st->sb, sys->body_to_sb[anc], sA, Js, NULL, err);
    if (rc) return rc;
    cols_from_sb(sys, 6, Js, J);
    for (int l = nch - 1; l >= 0; --l) {
        const tlbf_joint_desc *j = &d->joints[sys->body_joint[chain[l]]];
        axis_eval ax[6];
        tlbf_sys_joint_axes(j, st->qd, ax);
        /* w_a in F */
        double w[3][3], R[9], Racc[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
        for (int a = 0; a < 3; ++a) {
            tlbf_sys_mat3_vec(Racc, ax[a].dir, w[a]);
            tlbf_sys_rotation_about(ax[a].dir, ax[a].value, R);
            tlbf_mat3_mul(Racc, R, Racc);
        }
        double rel[3];
        for (int k = 0; k < 3; ++k)
            rel[k] = pG[k] - XM[l].p[k];
        for (int i = 0; i < n; ++i) {
            double om[3] = {0, 0, 0}, pd[3] = {0, 0, 0};
            for (int a = 0; a < 6; ++a) {
                double fd = 0;
                for (int m = 0; m < ax[a].n; ++m)
                    fd += ax[a].dvalue[m] * st->D[ax[a].coord[m] + (size_t)nd * i];
                if (fd == 0.0) continue;
                for (int k = 0; k < 3; ++k) {
                    if (a < 3)
                        om[k] += w[a][k] * fd;
                    else
                        pd[k] += ax[a].dir[k] * fd;
                }
            }
            double Om[3], V[3];
            tlbf_sys_mat3_vec(XF[l].R, om, Om);
            tlbf_sys_mat3_vec(XF[l].R, pd, V);
            V[0] += Om[1] * rel[2] - Om[2] * rel[1];
            V[1] += Om[2] * rel[0] - Om[0] * rel[2];
            V[2] += Om[0] * rel[1] - Om[1] * rel[0];
            for (int k = 0; k < 3; ++k) {
                J[k + 6 * (size_t)i] += Om[k];
                J[3 + k + 6 * (size_t)i] += V[k];
            }
        }
    }
    return 0;
}

/* The station and frame Jacobians of a kinematic-only body are computed
 * here, their bias term Jdot*u is not. */
static int no_kinematic_bias(const tlbf_system *sys, int body, const char *what, tlbf_error *err)
{
    return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                          "%s: body '%s' is kinematic-only (a massless body moved by couplings): "
                          "its Jacobian is available, its bias Jdot*u is not (pass NULL)",
                          what, sys->desc.bodies[body].name);
}

int tlbf_station_jacobian(const tlbf_system *sys, tlbf_state *st, int body, const double station[3],
                          double *J, double *Jdot_u, tlbf_error *err)
{
    int rc = check_body(sys, body, "tlbf_station_jacobian", 1, err);
    if (rc) return rc;
    if (sys->body_to_sb[body] < 0) {
        if (Jdot_u) return no_kinematic_bias(sys, body, "tlbf_station_jacobian", err);
        if (!J) return 0;
        rc = kinematic_frame_jacobian(sys, st, body, station, st->J6, err);
        for (int i = 0; !rc && i < sys->n; ++i)
            memcpy(J + 3 * (size_t)i, st->J6 + 6 * (size_t)i + 3, 3 * sizeof *J);
        return rc;
    }
    double *Js = st->scratch.matrix;
    rc = tlbf_sb_station_jacobian(sys->sb, st->sb, sys->body_to_sb[body], station, J ? Js : NULL,
                                  Jdot_u, err);
    if (!rc && J) cols_from_sb(sys, 3, Js, J);
    return rc;
}

int tlbf_frame_jacobian(const tlbf_system *sys, tlbf_state *st, int body, const double station[3],
                        double *J, double *Jdot_u, tlbf_error *err)
{
    int rc = check_body(sys, body, "tlbf_frame_jacobian", 1, err);
    if (rc) return rc;
    if (sys->body_to_sb[body] < 0) {
        if (Jdot_u) return no_kinematic_bias(sys, body, "tlbf_frame_jacobian", err);
        return J ? kinematic_frame_jacobian(sys, st, body, station, J, err) : 0;
    }
    double *Js = st->scratch.matrix;
    rc = tlbf_sb_frame_jacobian(sys->sb, st->sb, sys->body_to_sb[body], station, J ? Js : NULL,
                                Jdot_u, err);
    if (!rc && J) cols_from_sb(sys, 6, Js, J);
    return rc;
}

/* Pose of a kinematic-only body: parent pose * X_PF * X_FM(q) * X_BM^-1,
 * with the description coordinates in st->qd (filled by the caller). */
static int kinematic_pose(const tlbf_system *sys, tlbf_state *st, int body, tlbf_sb_transform *X,
                          tlbf_error *err)
{
    const tlbf_joint_desc *j = &sys->desc.joints[sys->body_joint[body]];
    tlbf_sb_transform XP, XPF, XFM, XBM, XMB;
    int rc = sys->body_to_sb[j->parent] >= 0
        ? tlbf_sb_body_pose(sys->sb, st->sb, sys->body_to_sb[j->parent], &XP, err)
        : kinematic_pose(sys, st, j->parent, &XP, err);
    if (rc) return rc;
    tlbf_sys_frame_to_transform(&j->in_parent, &XPF);
    tlbf_sys_frame_to_transform(&j->in_child, &XBM);
    tlbf_sys_joint_X_FM(j, st->qd, &XFM);
    tlbf_sys_transform_inv(&XBM, &XMB);
    tlbf_sys_transform_mul(&XP, &XPF, X);
    tlbf_sys_transform_mul(X, &XFM, X);
    tlbf_sys_transform_mul(X, &XMB, X);
    return 0;
}

int tlbf_body_pose(const tlbf_system *sys, tlbf_state *st, int body, tlbf_sb_transform *X_GB,
                   tlbf_error *err)
{
    int rc = check_body(sys, body, "tlbf_body_pose", 1, err);
    if (rc) return rc;
    if (sys->body_to_sb[body] >= 0)
        return tlbf_sb_body_pose(sys->sb, st->sb, sys->body_to_sb[body], X_GB, err);
    tlbf_sys_fill_desc(sys, st, 0);
    return kinematic_pose(sys, st, body, X_GB, err);
}

int tlbf_station_position(const tlbf_system *sys, tlbf_state *st, int body, const double station[3],
                          double p[3], tlbf_error *err)
{
    int rc = check_body(sys, body, "tlbf_station_position", 1, err);
    if (rc) return rc;
    if (sys->body_to_sb[body] >= 0)
        return tlbf_sb_station_position(sys->sb, st->sb, sys->body_to_sb[body], station, p, err);
    tlbf_sb_transform X;
    rc = tlbf_body_pose(sys, st, body, &X, err);
    if (rc) return rc;
    tlbf_sys_mat3_vec(X.R, station, p);
    for (int i = 0; i < 3; ++i)
        p[i] += X.p[i];
    return 0;
}

int tlbf_energy(const tlbf_system *sys, tlbf_state *st, double *kinetic, double *potential,
                tlbf_error *err)
{
    return tlbf_sb_energy(sys->sb, st->sb, kinetic, potential, err);
}
