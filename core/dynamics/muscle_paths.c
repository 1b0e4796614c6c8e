/* muscle_paths.c - the muscles' paths at a configuration: active points and
 * wrap poses in ground, the engine's solution, and the unit-tension forces
 * mapped to the path Jacobian L = dl/du through one frame Jacobian per body
 * (docs/paths.md, "Moment arms, the constraint manifold and continuity").
 * Allocation-free: every buffer was sized by tlbf_muscle_set_create. */
#include <lapacke.h>
#include <math.h>
#include <string.h>

#include "system_internal.h"

static void cross3(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* Body b's pose at this configuration, computed once per evaluation. */
static int body_pose(tlbf_muscle_set *set, tlbf_state *st, int b, const tlbf_sb_transform **X,
                     tlbf_error *err)
{
    if (!set->pose_done[b]) {
        int rc = tlbf_body_pose(set->sys, st, b, &set->pose[b], err);
        if (rc) return rc;
        set->pose_done[b] = 1;
    }
    *X = &set->pose[b];
    return 0;
}

/* A listed point's location in its body: fixed, or OpenSim 4's
 * MovingPathPoint (each coordinate a function of one model coordinate). */
static void point_location(const tlbf_path_point_desc *pt, const double *qd, double loc[3])
{
    if (pt->type != TLBF_POINT_MOVING) {
        memcpy(loc, pt->location, 3 * sizeof *loc);
        return;
    }
    for (int a = 0; a < 3; ++a) {
        double x = pt->moving_coordinate[a] >= 0 ? qd[pt->moving_coordinate[a]] : 0.0;
        loc[a] = tlbf_function_value(&pt->moving_function[a], &x);
    }
}

/* OpenSim's ConditionalPathPoint: active while its coordinate is inside the
 * closed range. */
static int point_active(const tlbf_path_point_desc *pt, const double *qd)
{
    if (pt->type != TLBF_POINT_CONDITIONAL) return 1;
    double q = qd[pt->coordinate];
    return q >= pt->range[0] && q <= pt->range[1];
}

/* Active points and wrap poses of muscle i in ground, then the engine. */
static int solve_path(tlbf_muscle_set *set, tlbf_state *st, int i, tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(set->sys);
    const tlbf_muscle_desc *m = &d->muscles[set->paths[i].desc_index];
    tlbf_msys_path *p = &set->paths[i];
    int na = 0, rc;
    for (int k = 0; k < m->n_points; ++k) {
        const tlbf_path_point_desc *pt = &m->points[k];
        if (!point_active(pt, set->qd)) continue;
        const tlbf_sb_transform *X;
        if ((rc = body_pose(set, st, pt->body, &X, err))) return rc;
        double loc[3];
        point_location(pt, set->qd, loc);
        tlbf_sys_mat3_vec(X->R, loc, p->points + 3 * na);
        for (int a = 0; a < 3; ++a)
            p->points[3 * na + a] += X->p[a];
        p->active[na++] = k;
    }
    if (na < 2)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "muscle '%s': only %d path point(s) active at this configuration "
                              "(conditional points out of range); a path needs 2",
                              m->name, na);
    p->in.n_active = na;
    for (int w = 0; w < p->layout.n_wraps; ++w) {
        int obj = p->wrap_object[w];
        const tlbf_sb_transform *X;
        if ((rc = body_pose(set, st, d->wrap_objects[obj].body, &X, err))) return rc;
        tlbf_sb_transform XW;
        tlbf_sys_transform_mul(X, &set->wrap_frame[obj], &XW);
        memcpy(p->wrap_pose[w].R, XW.R, sizeof XW.R);
        memcpy(p->wrap_pose[w].p, XW.p, sizeof XW.p);
    }
    if (set->engine == TLBF_PATHS_SIMBODY)
        rc = tlbf_sb_paths_solve(set->sb_paths, i, &p->in, &p->out, err);
    else
        rc = set->arc_samples ? tlbf_wrap_path_solve_drawn(set->surfaces, &p->layout, &p->in,
                                                           &p->out, set->arc_samples, err)
                              : tlbf_wrap_path_solve(set->surfaces, &p->layout, &p->in, &p->out, err);
    if (rc) return rc;
    if (!isfinite(p->out.length))
        return tlbf_error_set(err, TLBF_ENUMERIC, "muscle '%s': the %s engine gave length %g",
                              m->name, tlbf_path_engine_name(set->engine), p->out.length);
    set->length[i] = p->out.length;
    return 0;
}

/* Add a wrench (moment about point `at`, force) to muscle i's wrench on
 * body b, moved to the body origin. */
static void add_wrench(tlbf_muscle_set *set, int i, int b, const double at[3],
                       const double moment[3], const double force[3])
{
    double *w = set->wrench + 6 * ((size_t)i * set->nb + b);
    const double *o = set->pose[b].p;
    double rel[3] = {at[0] - o[0], at[1] - o[1], at[2] - o[2]}, mo[3];
    cross3(rel, force, mo);
    for (int k = 0; k < 3; ++k) {
        w[k] += mo[k] + (moment ? moment[k] : 0.0);
        w[3 + k] += force[k];
    }
    set->wrench_used[(size_t)i * set->nb + b] = 1;
}

/* Muscle i's unit-tension forces as wrenches per body about the body
 * origins, and a moving point's own motion dp_B/dq_desc as generalized
 * forces per description coordinate (g_desc). */
static void collect_wrenches(tlbf_muscle_set *set, int i)
{
    const tlbf_model_desc *d = tlbf_system_desc(set->sys);
    const tlbf_muscle_desc *m = &d->muscles[set->paths[i].desc_index];
    const tlbf_msys_path *p = &set->paths[i];
    for (int a = 0; a < p->in.n_active; ++a) {
        const tlbf_path_point_desc *pt = &m->points[p->active[a]];
        const double *F = p->point_force + 3 * a, *R = set->pose[pt->body].R;
        add_wrench(set, i, pt->body, p->points + 3 * a, NULL, F);
        if (pt->type != TLBF_POINT_MOVING) continue;
        for (int ax = 0; ax < 3; ++ax) {
            int c = pt->moving_coordinate[ax];
            if (c < 0) continue;
            double x = set->qd[c];
            double slope = tlbf_function_derivative(&pt->moving_function[ax], &x, 1, (int[]){0});
            double along = R[3 * ax] * F[0] + R[3 * ax + 1] * F[1] + R[3 * ax + 2] * F[2];
            set->g_desc[(size_t)c + (size_t)set->nd * i] += along * slope;
        }
    }
    for (int w = 0; w < p->layout.n_wraps; ++w) {
        int b = d->wrap_objects[p->wrap_object[w]].body;
        add_wrench(set, i, b, p->wrap_pose[w].p, p->wrap_force + 6 * w, p->wrap_force + 6 * w + 3);
    }
}

/* Body p's frame Jacobian from its child c's (docs/paths.md): the same
 * angular columns and, moved to p's origin, the same linear ones, but for
 * the columns of the joint between them, which do not move p. */
static int derive_parent(tlbf_muscle_set *set, tlbf_state *st, int c, int p, tlbf_error *err)
{
    const tlbf_system *sys = set->sys;
    const tlbf_sb_transform *Xp, *Xc;
    int rc = body_pose(set, st, p, &Xp, err);
    if (!rc) rc = body_pose(set, st, c, &Xc, err);
    if (rc) return rc;
    int n = set->n;
    double d[3] = {Xp->p[0] - Xc->p[0], Xp->p[1] - Xc->p[1], Xp->p[2] - Xc->p[2]};
    const double *Jc = set->Jb + 6 * (size_t)n * c;
    double *Jp = set->Jb + 6 * (size_t)n * p;
    for (int j = 0; j < n; ++j) {
        const double *w = Jc + 6 * (size_t)j;
        double *o = Jp + 6 * (size_t)j, wd[3];
        cross3(w, d, wd);
        for (int k = 0; k < 3; ++k) {
            o[k] = w[k];
            o[3 + k] = w[3 + k] + wd[k];
        }
    }
    const tlbf_joint_desc *jt = &sys->desc.joints[sys->body_joint[c]];
    for (int a = 0; a < jt->n_coords; ++a) {
        int si = sys->desc_to_sys[jt->coords[a]];
        if (si >= 0) memset(Jp + 6 * (size_t)si, 0, 6 * sizeof *Jp);
    }
    set->J_done[p] = 1;
    return 0;
}

/* Frame Jacobians of every body a path touches: from Simbody for the
 * deepest, derived for their ancestors where the joints allow. */
static int body_jacobians(tlbf_muscle_set *set, tlbf_state *st, tlbf_error *err)
{
    const tlbf_system *sys = set->sys;
    static const double origin[3] = {0, 0, 0};
    int r = set->r, nb = set->nb;
    memset(set->J_done, 0, (size_t)nb);
    for (int k = 0; k < nb; ++k) {
        int b = set->depth_order[k], used = 0;
        for (int i = 0; i < r && !used; ++i)
            used = set->wrench_used[(size_t)i * nb + b];
        if (!used || b == 0 || set->J_done[b]) continue; /* ground does not move */
        int rc =
            tlbf_frame_jacobian(sys, st, b, origin, set->Jb + 6 * (size_t)set->n * b, NULL, err);
        if (rc) return rc;
        set->J_done[b] = 1;
        for (int c = b; set->derives_parent[c]; c = sys->desc.joints[sys->body_joint[c]].parent) {
            int p = sys->desc.joints[sys->body_joint[c]].parent;
            if (set->J_done[p]) break;
            if ((rc = derive_parent(set, st, c, p, err))) return rc;
        }
    }
    return 0;
}

/* L = -(sum_B J_B^T W_B + D^T g_desc): one frame Jacobian per body that any
 * path touches, shared by every muscle on it. */
static int map_to_coordinates(tlbf_muscle_set *set, tlbf_state *st, tlbf_error *err)
{
    int r = set->r, n = set->n, nb = set->nb, nd = set->nd;
    const int tree = set->kinematics == TLBF_MUSCLE_KINEMATICS_TREE;
    memset(set->L, 0, (size_t)r * n * sizeof *set->L);
    int rc = tree ? 0 : body_jacobians(set, st, err);
    if (rc) return rc;
    for (int b = 1; b < nb; ++b) {
        if (!set->J_done[b]) continue;
        const double *J = set->Jb + 6 * (size_t)n * b;
        for (int i = 0; i < r; ++i) {
            if (!set->wrench_used[(size_t)i * nb + b]) continue;
            const double *w = set->wrench + 6 * ((size_t)i * nb + b);
            for (int j = 0; j < n; ++j) {
                const double *Jj = J + 6 * (size_t)j;
                double t = 0.0;
                for (int k = 0; k < 6; ++k)
                    t += Jj[k] * w[k];
                set->L[i + (size_t)r * j] -= t;
            }
        }
    }
    if (!set->has_moving) return 0;
    if (!tree) tlbf_sys_fill_D(set->sys, st); /* st->qd was filled by tlbf_state_desc_q */
    for (int i = 0; i < r; ++i)
        for (int c = 0; c < nd; ++c) {
            double g = set->g_desc[(size_t)c + (size_t)nd * i];
            if (g == 0.0) continue;
            for (int j = 0; j < n; ++j)
                set->L[i + (size_t)r * j] -= g * st->D[(size_t)c + (size_t)nd * j];
        }
    return 0;
}

int tlbf_msys_eval_paths(tlbf_muscle_set *set, tlbf_state *st, int jacobian, tlbf_error *err)
{
    tlbf_state_desc_q(set->sys, st, set->qd, NULL);
    memset(set->pose_done, 0, (size_t)set->nb * sizeof *set->pose_done);
    if (set->kinematics == TLBF_MUSCLE_KINEMATICS_TREE) {
        /* every pose (and Jacobian) the paths need, before any path */
        memset(set->J_done, 0, (size_t)set->nb);
        if (jacobian) tlbf_sys_fill_D(set->sys, st); /* st->qd: tlbf_state_desc_q */
        tlbf_msys_tree_kinematics(set, st, jacobian);
    }
    int first = 0;
    tlbf_error e;
    for (int i = 0; i < set->r; ++i) {
        int rc = solve_path(set, st, i, first ? &e : err);
        set->solved[i] = rc == 0;
        if (rc) {
            set->length[i] = NAN;
            if (!first) first = rc;
        }
    }
    if (jacobian) {
        memset(set->wrench, 0, 6 * (size_t)set->r * set->nb * sizeof *set->wrench);
        memset(set->wrench_used, 0, (size_t)set->r * set->nb);
        if (set->has_moving) memset(set->g_desc, 0, (size_t)set->nd * set->r * sizeof *set->g_desc);
        for (int i = 0; i < set->r; ++i)
            if (set->solved[i]) collect_wrenches(set, i);
        int rc = map_to_coordinates(set, st, first ? &e : err);
        if (rc) return rc;
        for (int i = 0; i < set->r; ++i)
            for (int j = 0; !set->solved[i] && j < set->n; ++j)
                set->L[i + (size_t)set->r * j] = NAN;
    }
    return first;
}

int tlbf_muscle_paths(tlbf_muscle_set *set, tlbf_state *st, double *length, double *L, double *ldot,
                      tlbf_error *err)
{
    if (!set || !st) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_muscle_paths: NULL argument");
    int rc = tlbf_msys_eval_paths(set, st, L || ldot, err);
    int r = set->r, n = set->n;
    if (length) memcpy(length, set->length, (size_t)r * sizeof *length);
    if (L) memcpy(L, set->L, (size_t)r * n * sizeof *L);
    if (ldot) {
        tlbf_state_get_u(set->sys, st, set->u);
        for (int i = 0; i < r; ++i) {
            double s = 0.0;
            for (int j = 0; j < n; ++j)
                s += set->L[i + (size_t)r * j] * set->u[j];
            ldot[i] = s;
        }
    }
    return rc;
}

/* E into set->E: identity rows on the independents, E_dep = -Phi_dep^-1
 * Phi_ind (LAPACKE_dgesv, column-major: no allocation). */
static int constraint_basis(tlbf_muscle_set *set, tlbf_state *st, tlbf_error *err)
{
    int n = set->n, nc = set->nc, p = set->p;
    memset(set->E, 0, (size_t)n * p * sizeof *set->E);
    for (int k = 0; k < p; ++k)
        set->E[set->indep[k] + (size_t)n * k] = 1.0;
    if (!nc) return 0;
    int rc = tlbf_constraint_jacobian(set->sys, st, set->Phi, err);
    if (rc) return rc;
    for (int k = 0; k < nc; ++k)
        memcpy(set->A + (size_t)nc * k, set->Phi + (size_t)nc * set->dep[k],
               (size_t)nc * sizeof *set->A);
    for (int k = 0; k < p; ++k)
        for (int m = 0; m < nc; ++m)
            set->X[m + (size_t)nc * k] = -set->Phi[m + (size_t)nc * set->indep[k]];
    lapack_int info = LAPACKE_dgesv(LAPACK_COL_MAJOR, nc, p, set->A, nc, set->ipiv, set->X, nc);
    if (info != 0)
        return tlbf_error_set(err, TLBF_ERANK,
                              "constraint basis: the constraint Jacobian's columns of the coupled "
                              "coordinates are singular (LAPACK dgesv info %d)",
                              (int)info);
    for (int k = 0; k < p; ++k)
        for (int m = 0; m < nc; ++m)
            set->E[set->dep[m] + (size_t)n * k] = set->X[m + (size_t)nc * k];
    return 0;
}

int tlbf_muscle_set_constraint_basis(tlbf_muscle_set *set, tlbf_state *st, double *E,
                                     tlbf_error *err)
{
    if (!set || !st || !E)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_muscle_set_constraint_basis: NULL argument");
    int rc = constraint_basis(set, st, err);
    if (!rc) memcpy(E, set->E, (size_t)set->n * set->p * sizeof *E);
    return rc;
}

int tlbf_muscle_moment_arms(tlbf_muscle_set *set, tlbf_state *st, double *length,
                            double *moment_arm, tlbf_error *err)
{
    if (!set || !st || !moment_arm)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_muscle_moment_arms: NULL argument");
    int path_rc = tlbf_msys_eval_paths(set, st, 1, err);
    tlbf_error e;
    int rc = constraint_basis(set, st, path_rc ? &e : err);
    if (rc) return rc;
    int r = set->r, n = set->n, p = set->p;
    for (int k = 0; k < p; ++k)
        for (int i = 0; i < r; ++i) {
            double s = 0.0;
            for (int j = 0; j < n; ++j)
                s += set->L[i + (size_t)r * j] * set->E[j + (size_t)n * k];
            moment_arm[i + (size_t)r * k] = -s;
        }
    if (length) memcpy(length, set->length, (size_t)r * sizeof *length);
    return path_rc;
}
