/* muscle_kinematics.c - the body poses and frame Jacobians the muscle set's
 * paths need, composed in C from the description's joints (the tree route,
 * docs/paths.md "Speed"): once per evaluation, every body a path point or a
 * wrap object sits on and their ancestors, parents first,
 *   X_GB = X_GP X_PF X_FM(q) X_MB,
 *   J_B  = J_P moved to B's origin + the joint's own columns,
 * with the joint's columns those of kinematic_frame_jacobian in
 * system_query.c (omega = R_GF sum_a w_a dx_a/du, v = R_GF pdot + omega x
 * (o_B - o_M)). Simbody would need realize(Position) and, per body,
 * calcFrameJacobian's n products with the whole system Jacobian; this is a
 * few hundred flops per body and allocation-free. Simbody's u equal qdot
 * for welds, pins, universals, gimbals and its custom mobilizer, which is
 * why those are the joints this route serves. */
#include <stdlib.h>
#include <string.h>

#include "system_internal.h"

/* Can the tree route give body b's velocity columns (u = qdot)? */
static int joint_allows_tree(const tlbf_joint_desc *j)
{
    switch (j->type) {
    case TLBF_JOINT_WELD:
    case TLBF_JOINT_PIN:
    case TLBF_JOINT_UNIVERSAL:
    case TLBF_JOINT_GIMBAL:
    case TLBF_JOINT_CUSTOM: return 1;
    default: return 0;
    }
}

static void mark_with_ancestors(const tlbf_system *sys, unsigned char *need, int b)
{
    for (; b > 0 && !need[b]; b = sys->desc.joints[sys->body_joint[b]].parent)
        need[b] = 1;
}

int tlbf_msys_kinematics_init(tlbf_muscle_set *set, tlbf_error *err)
{
    const tlbf_system *sys = set->sys;
    const tlbf_model_desc *d = &sys->desc;
    int nb = set->nb;
    set->tree_order = calloc((size_t)nb + 1, sizeof *set->tree_order);
    set->X_PF = calloc((size_t)nb + 1, sizeof *set->X_PF);
    set->X_MB = calloc((size_t)nb + 1, sizeof *set->X_MB);
    if (!set->tree_order || !set->X_PF || !set->X_MB)
        return tlbf_error_set(err, TLBF_ENOMEM, "muscle set: out of memory");
    unsigned char *need = set->J_done; /* nb bytes of scratch until the first evaluation */
    memset(need, 0, (size_t)nb);
    for (int i = 0; i < set->r; ++i) {
        const tlbf_muscle_desc *m = &d->muscles[set->paths[i].desc_index];
        for (int k = 0; k < m->n_points; ++k)
            mark_with_ancestors(sys, need, m->points[k].body);
        for (int w = 0; w < set->paths[i].layout.n_wraps; ++w)
            mark_with_ancestors(sys, need, d->wrap_objects[set->paths[i].wrap_object[w]].body);
    }
    set->tree_ok = 1;
    set->n_tree = 0;
    for (int k = nb - 1; k >= 0; --k) { /* depth_order is deepest first */
        int b = set->depth_order[k];
        if (b == 0 || !need[b]) continue;
        const tlbf_joint_desc *j = &d->joints[sys->body_joint[b]];
        set->tree_ok &= joint_allows_tree(j);
        set->tree_order[set->n_tree++] = b;
        tlbf_sb_transform X_BM;
        tlbf_sys_frame_to_transform(&j->in_parent, &set->X_PF[b]);
        tlbf_sys_frame_to_transform(&j->in_child, &X_BM);
        tlbf_sys_transform_inv(&X_BM, &set->X_MB[b]);
    }
    memset(need, 0, (size_t)nb);
    set->kinematics = set->tree_ok ? TLBF_MUSCLE_KINEMATICS_TREE : TLBF_MUSCLE_KINEMATICS_SIMBODY;
    return 0;
}

/* X_FM from the joint's axes: R = R(x0, a0) R(x1, a1) R(x2, a2) and
 * p = x3 a3 + x4 a4 + x5 a5, as tlbf_sys_joint_X_FM; w[a] = the rotation
 * axes in F (a0, R1 a1, R1 R2 a2). */
static void joint_motion(const tlbf_sys_axis ax[6], tlbf_sb_transform *X, double w[3][3])
{
    tlbf_sys_identity_transform(X);
    for (int a = 0; a < 3; ++a) {
        tlbf_sys_mat3_vec(X->R, ax[a].dir, w[a]);
        if (ax[a].value == 0.0) continue;
        double R[9];
        tlbf_sys_rotation_about(ax[a].dir, ax[a].value, R);
        tlbf_mat3_mul(X->R, R, X->R);
    }
    for (int a = 3; a < 6; ++a)
        for (int k = 0; k < 3; ++k)
            X->p[k] += ax[a].value * ax[a].dir[k];
}

/* Body b's frame Jacobian at its origin from its parent's (NULL: ground)
 * and its joint's own columns; X_GF and X_GM are the joint frames in
 * ground. */
static void body_jacobian(const tlbf_muscle_set *set, const tlbf_state *st, int b, const double *Jp,
                          const double *op, const tlbf_sys_axis ax[6], double w[3][3],
                          const tlbf_sb_transform *X_GF, const tlbf_sb_transform *X_GM)
{
    int n = set->n, nd = set->nd;
    const double *ob = set->pose[b].p;
    double *J = set->Jb + 6 * (size_t)n * b;
    double d[3] = {ob[0] - (op ? op[0] : 0), ob[1] - (op ? op[1] : 0), ob[2] - (op ? op[2] : 0)};
    double rel[3] = {ob[0] - X_GM->p[0], ob[1] - X_GM->p[1], ob[2] - X_GM->p[2]};
    int moving[6], n_moving = 0; /* the axes that depend on a coordinate */
    for (int a = 0; a < 6; ++a)
        if (ax[a].n > 0) moving[n_moving++] = a;
    for (int i = 0; i < n; ++i) {
        double *o = J + 6 * (size_t)i;
        if (Jp) {
            const double *c = Jp + 6 * (size_t)i;
            o[0] = c[0], o[1] = c[1], o[2] = c[2];
            o[3] = c[3] + c[1] * d[2] - c[2] * d[1];
            o[4] = c[4] + c[2] * d[0] - c[0] * d[2];
            o[5] = c[5] + c[0] * d[1] - c[1] * d[0];
        } else {
            memset(o, 0, 6 * sizeof *o);
        }
        double om[3] = {0, 0, 0}, pd[3] = {0, 0, 0};
        int moves = 0;
        for (int k = 0; k < n_moving; ++k) {
            const int a = moving[k];
            double fd = 0;
            for (int m = 0; m < ax[a].n; ++m)
                fd += ax[a].dvalue[m] * st->D[ax[a].coord[m] + (size_t)nd * i];
            if (fd == 0.0) continue;
            moves = 1;
            const double *dir = a < 3 ? w[a] : ax[a].dir;
            double *acc = a < 3 ? om : pd;
            for (int e = 0; e < 3; ++e)
                acc[e] += dir[e] * fd;
        }
        if (!moves) continue;
        double Om[3], V[3];
        tlbf_sys_mat3_vec(X_GF->R, om, Om);
        tlbf_sys_mat3_vec(X_GF->R, pd, V);
        o[0] += Om[0], o[1] += Om[1], o[2] += Om[2];
        o[3] += V[0] + Om[1] * rel[2] - Om[2] * rel[1];
        o[4] += V[1] + Om[2] * rel[0] - Om[0] * rel[2];
        o[5] += V[2] + Om[0] * rel[1] - Om[1] * rel[0];
    }
}

void tlbf_msys_tree_kinematics(tlbf_muscle_set *set, const tlbf_state *st, int jacobian)
{
    const tlbf_system *sys = set->sys;
    const tlbf_model_desc *d = &sys->desc;
    tlbf_sys_identity_transform(&set->pose[0]);
    set->pose_done[0] = 1;
    for (int k = 0; k < set->n_tree; ++k) {
        int b = set->tree_order[k];
        const tlbf_joint_desc *j = &d->joints[sys->body_joint[b]];
        tlbf_sys_axis ax[6];
        tlbf_sys_joint_axes(j, set->qd, ax);
        tlbf_sb_transform X_FM, X_GF, X_GM;
        double w[3][3];
        joint_motion(ax, &X_FM, w);
        tlbf_sys_transform_mul(&set->pose[j->parent], &set->X_PF[b], &X_GF);
        tlbf_sys_transform_mul(&X_GF, &X_FM, &X_GM);
        tlbf_sys_transform_mul(&X_GM, &set->X_MB[b], &set->pose[b]);
        set->pose_done[b] = 1;
        if (!jacobian) continue;
        int p = j->parent;
        body_jacobian(set, st, b, p > 0 ? set->Jb + 6 * (size_t)set->n * p : NULL,
                      p > 0 ? set->pose[p].p : NULL, ax, w, &X_GF, &X_GM);
        set->J_done[b] = 1;
    }
}

int tlbf_muscle_set_use_kinematics(tlbf_muscle_set *set, tlbf_muscle_kinematics k, tlbf_error *err)
{
    if (!set) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_muscle_set_use_kinematics: NULL set");
    if (k != TLBF_MUSCLE_KINEMATICS_TREE && k != TLBF_MUSCLE_KINEMATICS_SIMBODY)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "tlbf_muscle_set_use_kinematics: unknown route %d (tree or simbody)",
                              (int)k);
    if (k == TLBF_MUSCLE_KINEMATICS_TREE && !set->tree_ok) {
        const tlbf_model_desc *d = &set->sys->desc;
        for (int i = 0; i < set->n_tree; ++i) {
            const tlbf_joint_desc *j = &d->joints[set->sys->body_joint[set->tree_order[i]]];
            if (!joint_allows_tree(j))
                return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                                      "muscle set: joint '%s' is a ball or free joint (its u are "
                                      "not qdot), so the muscle paths' kinematics must come from "
                                      "Simbody",
                                      j->name);
        }
    }
    set->kinematics = k;
    return 0;
}

tlbf_muscle_kinematics tlbf_muscle_set_kinematics(const tlbf_muscle_set *set)
{
    return set->kinematics;
}
