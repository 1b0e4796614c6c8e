/* system.c - a model description compiled into a Simbody system through the
 * bridge's builder (tlbf_dynamics.h).
 *
 * Compilation, in order:
 *   1. validate the description and copy it;
 *   2. classify every coordinate: system (unlocked), locked (compiled as a
 *      constant at default_value) or kinematic-only (a coordinate of a massless
 *      muscle-point body that is omitted from the dynamics, see below);
 *   3. walk the joints in topological order from ground and add one bridge body
 *      per kept description body; locked axes become constants, joints whose
 *      coordinates are all locked become welds with the composed transform;
 *   4. add the couplings in description order (inactive ones skipped, those
 *      with a locked dependent dropped with a note, locked independents folded
 *      into the function as constants);
 *   5. build index maps between the system order (unlocked coordinates in
 *      description order) and the bridge's q order.
 *
 * Massless bodies (docs/system.md): a body with mass < 1e-12 kg whose whole
 * subtree is massless and whose every unlocked mobility (and every one in its
 * subtree) is the dependent of an active coupling is a kinematic-only body
 * (the 22 moving muscle-point bodies of Holzbaur's upper_limb.osim): it is left
 * out of the Simbody system, and its pose is computed from its parent's pose
 * and its joint's transform. Any other massless body that moves makes
 * Simbody's articulated-body dynamics singular and is an error.
 *
 * Queries permute between the two orders with index maps and per-state
 * scratch sized at creation: no allocation per query. */
#include "tlbf_dynamics.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MASSLESS 1e-12

enum { COORD_SYSTEM = 0, COORD_LOCKED = 1, COORD_KINEMATIC = 2 };

struct tlbf_system {
    tlbf_model_desc desc;
    tlbf_sb_model *sb;
    int n, nc;
    int *sys_to_desc;   /* n */
    int *desc_to_sys;   /* desc.n_coords, -1 when not a system coordinate */
    int *sys_to_sb;     /* n: bridge q (= u) index of system coordinate i */
    int *coord_kind;    /* desc.n_coords: COORD_* */
    int *body_to_sb;    /* desc.n_bodies: bridge body index, -1 kinematic-only */
    int *body_joint;    /* desc.n_bodies: joint whose child it is, -1 ground */
    int *coupling_of;   /* desc.n_coords: coupling whose dependent it is, -1 */
    int *assemble_order;/* couplings (active, unlocked dependent) in dependency order */
    int n_assemble;
    int *row_coupling;  /* nc: description coupling of each constraint row */
    int n_kinematic;    /* kinematic-only bodies */
    int conservative;
    tlbf_notes notes;
};

struct tlbf_state {
    tlbf_sb_state *sb;
    int owns_sb;
    double *qd, *ud;    /* description-sized scratch (all coordinates) */
    double *w;          /* bridge-ordered scratch: 12 n + n n + nc n + nc */
    double *v;          /* system-ordered scratch: n */
    double *D;          /* n_coords x n: d q_desc / d q_sys (kinematic Jacobians) */
    double *J6;         /* 6 x n */
};

/* ------------------------------------------------------------ small helpers */

static void add_note(tlbf_system *sys, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

static void add_note(tlbf_system *sys, const char *fmt, ...)
{
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    char **nl = realloc(sys->notes.lines, (size_t)(sys->notes.count + 1) * sizeof *nl);
    if (!nl)
        return;
    sys->notes.lines = nl;
    size_t len = strlen(buf) + 1;
    char *s = malloc(len);
    if (!s)
        return;
    memcpy(s, buf, len);
    nl[sys->notes.count++] = s;
}

static const char *src_name(const tlbf_model_desc *d)
{
    return d->source && d->source[0] ? d->source : (d->name && d->name[0] ? d->name : "model");
}

/* C = A B for column-major 3x3 matrices. */
static void mat3_mul(const double A[9], const double B[9], double C[9])
{
    double T[9];
    for (int j = 0; j < 3; ++j)
        for (int i = 0; i < 3; ++i)
            T[i + 3 * j] = A[i] * B[3 * j] + A[i + 3] * B[1 + 3 * j] + A[i + 6] * B[2 + 3 * j];
    memcpy(C, T, sizeof T);
}

static void mat3_vec(const double A[9], const double x[3], double y[3])
{
    double t[3];
    for (int i = 0; i < 3; ++i)
        t[i] = A[i] * x[0] + A[i + 3] * x[1] + A[i + 6] * x[2];
    memcpy(y, t, sizeof t);
}

static void identity_transform(tlbf_sb_transform *X)
{
    memset(X, 0, sizeof *X);
    X->R[0] = X->R[4] = X->R[8] = 1.0;
}

/* C = A * B (compose rigid transforms: frame B given in A, A in its parent). */
static void transform_mul(const tlbf_sb_transform *A, const tlbf_sb_transform *B,
                          tlbf_sb_transform *C)
{
    tlbf_sb_transform T;
    mat3_mul(A->R, B->R, T.R);
    mat3_vec(A->R, B->p, T.p);
    for (int i = 0; i < 3; ++i)
        T.p[i] += A->p[i];
    *C = T;
}

/* inverse of a rigid transform */
static void transform_inv(const tlbf_sb_transform *A, tlbf_sb_transform *C)
{
    tlbf_sb_transform T;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            T.R[i + 3 * j] = A->R[j + 3 * i];
    mat3_vec(T.R, A->p, T.p);
    for (int i = 0; i < 3; ++i)
        T.p[i] = -T.p[i];
    *C = T;
}

static void frame_to_transform(const tlbf_frame_desc *f, tlbf_sb_transform *X)
{
    tlbf_rotation_from_xyz(f->rotation_xyz, X->R);
    memcpy(X->p, f->translation, sizeof X->p);
}

/* Rotation by angle a about the unit vector k (Rodrigues), column-major. */
static void rotation_about(const double k[3], double a, double R[9])
{
    const double c = cos(a), s = sin(a), v = 1.0 - c;
    const double x = k[0], y = k[1], z = k[2];
    R[0] = c + x * x * v;     R[3] = x * y * v - z * s; R[6] = x * z * v + y * s;
    R[1] = y * x * v + z * s; R[4] = c + y * y * v;     R[7] = y * z * v - x * s;
    R[2] = z * x * v - y * s; R[5] = z * y * v + x * s; R[8] = c + z * z * v;
}

static int normalize3(const double a[3], double out[3])
{
    double n = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    if (!(n > 1e-12))
        return -1;
    for (int i = 0; i < 3; ++i)
        out[i] = a[i] / n;
    return 0;
}

static double cross_norm(const double a[3], const double b[3])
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
static void joint_X_FM(const tlbf_joint_desc *j, const double *qd, tlbf_sb_transform *X)
{
    identity_transform(X);
    double R[9];
    static const double ex[3] = {1, 0, 0}, ey[3] = {0, 1, 0}, ez[3] = {0, 0, 1};
    const double *unit[3] = {ex, ey, ez};
    switch (j->type) {
    case TLBF_JOINT_WELD:
    case TLBF_JOINT_TYPE_COUNT:
        break;
    case TLBF_JOINT_PIN:
        rotation_about(ez, qd[j->coords[0]], X->R);
        break;
    case TLBF_JOINT_UNIVERSAL:
    case TLBF_JOINT_GIMBAL:
    case TLBF_JOINT_BALL:
    case TLBF_JOINT_FREE: {
        int nr = j->type == TLBF_JOINT_UNIVERSAL ? 2 : 3;
        for (int k = 0; k < nr; ++k) {
            rotation_about(unit[k], qd[j->coords[k]], R);
            mat3_mul(X->R, R, X->R);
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
            if (val[a] == 0.0 || normalize3(j->axes[a].axis, k))
                continue;
            rotation_about(k, val[a], R);
            mat3_mul(X->R, R, X->R);
        }
        for (int a = 3; a < 6; ++a) {
            double k[3];
            if (val[a] == 0.0 || normalize3(j->axes[a].axis, k))
                continue;
            for (int i = 0; i < 3; ++i)
                X->p[i] += val[a] * k[i];
        }
        break;
    }
    }
}

/* ---------------------------------------------------------- function folding */

/* Specialize f(x_0..x_{n-1}) with the arguments whose fixed[k] flag is set held
 * at value[k]: out takes the remaining arguments in order. Linear functions
 * fold into the intercept; other function types take one argument, so either
 * nothing or everything is fixed. */
static int fold_function(const tlbf_function *f, int n_args, const int *fixed,
                         const double *value, tlbf_function *out, int *free_pos, int *n_free,
                         const char *what, tlbf_error *err)
{
    double x[6] = {0};
    int nf = 0, nfixed = 0;
    for (int k = 0; k < n_args; ++k) {
        if (fixed[k]) {
            x[k] = value[k];
            ++nfixed;
        } else {
            free_pos[nf++] = k;
        }
    }
    *n_free = nf;
    memset(out, 0, sizeof *out);
    if (nfixed == 0)
        return tlbf_function_copy(out, f, err);
    if (nf == 0)
        return tlbf_function_make_constant(out, tlbf_function_value(f, x), err);
    if (f->type != TLBF_FN_LINEAR)
        return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                              "%s: a non-linear function of several coordinates with some of "
                              "them locked cannot be specialized",
                              what);
    /* intercept: value with the free arguments at 0; slopes: its (constant)
     * partial derivatives, so the scale factor is carried exactly. */
    double slopes[6];
    for (int k = 0; k < nf; ++k) {
        int comp = free_pos[k];
        slopes[k] = tlbf_function_derivative(f, x, 1, &comp);
    }
    return tlbf_function_make_linear(out, nf, slopes, tlbf_function_value(f, x), err);
}

/* -------------------------------------------------------------- compilation */

void tlbf_system_free(tlbf_system *sys)
{
    if (!sys)
        return;
    tlbf_sb_model_free(sys->sb);
    tlbf_model_desc_free(&sys->desc);
    free(sys->sys_to_desc);
    free(sys->desc_to_sys);
    free(sys->sys_to_sb);
    free(sys->coord_kind);
    free(sys->body_to_sb);
    free(sys->body_joint);
    free(sys->coupling_of);
    free(sys->assemble_order);
    free(sys->row_coupling);
    for (int i = 0; i < sys->notes.count; ++i)
        free(sys->notes.lines[i]);
    free(sys->notes.lines);
    free(sys);
}

/* Make the axis triple a[first..first+3) linearly independent (Simbody asserts
 * it) by replacing the directions of axes whose function is identically 0,
 * which move nothing, with directions completing an orthonormal basis.
 * Mirrors OpenSim's SpatialTransform::constructIndependentAxes. */
static int repair_axes(tlbf_sb_axis *ax, const int *unused, int first, const char *jname,
                       tlbf_error *err)
{
    double *a[3] = {ax[first].axis, ax[first + 1].axis, ax[first + 2].axis};
    int ok = 1;
    for (int i = 0; i < 3 && ok; ++i)
        for (int k = i + 1; k < 3; ++k)
            if (cross_norm(a[i], a[k]) < 1e-3) {
                ok = 0;
                break;
            }
    if (ok) {
        /* also require the triple not to be coplanar */
        double c0 = a[0][1] * a[1][2] - a[0][2] * a[1][1], c1 = a[0][2] * a[1][0] - a[0][0] * a[1][2],
               c2 = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        if (fabs(c0 * a[2][0] + c1 * a[2][1] + c2 * a[2][2]) > 1e-3)
            return 0;
    }
    double basis[3][3];
    int nb = 0;
    for (int i = 0; i < 3; ++i) {
        if (unused[first + i])
            continue;
        double v[3];
        memcpy(v, a[i], sizeof v);
        for (int b = 0; b < nb; ++b) {
            double d = v[0] * basis[b][0] + v[1] * basis[b][1] + v[2] * basis[b][2];
            for (int c = 0; c < 3; ++c)
                v[c] -= d * basis[b][c];
        }
        if (normalize3(v, basis[nb]))
            return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                                  "joint '%s': its %s axes that move are linearly dependent "
                                  "(Simbody's function-based mobilizer needs independent axes)",
                                  jname, first == 0 ? "rotation" : "translation");
        ++nb;
    }
    static const double e[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int i = 0; i < 3; ++i) {
        if (!unused[first + i])
            continue;
        for (int c = 0; c < 3; ++c) {
            double v[3] = {e[c][0], e[c][1], e[c][2]};
            for (int b = 0; b < nb; ++b) {
                double d = v[0] * basis[b][0] + v[1] * basis[b][1] + v[2] * basis[b][2];
                for (int k = 0; k < 3; ++k)
                    v[k] -= d * basis[b][k];
            }
            if (!normalize3(v, basis[nb]) &&
                sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) > 0.1) {
                memcpy(a[i], basis[nb], sizeof basis[nb]);
                ++nb;
                break;
            }
        }
    }
    return 0;
}

/* Compile description joint j (child body not kinematic-only) into a bridge
 * joint; mob_desc[0..*n_mob) receives the description coordinates of its
 * mobilities in bridge order. fn[] receives functions to keep alive until the
 * builder has copied them (caller frees). */
static int compile_joint(tlbf_system *sys, int ji, const double *qdef, tlbf_sb_joint *out,
                         int *n_mob, int mob_desc[6], tlbf_function fn[6], tlbf_error *err)
{
    const tlbf_model_desc *d = &sys->desc;
    const tlbf_joint_desc *j = &d->joints[ji];
    memset(out, 0, sizeof *out);
    frame_to_transform(&j->in_parent, &out->X_PF);
    frame_to_transform(&j->in_child, &out->X_BM);
    *n_mob = 0;
    int n_locked = 0;
    for (int k = 0; k < j->n_coords; ++k)
        n_locked += sys->coord_kind[j->coords[k]] == COORD_LOCKED;
    int all_locked = n_locked == j->n_coords;

    if (j->type == TLBF_JOINT_WELD || (all_locked && j->type != TLBF_JOINT_CUSTOM)) {
        out->type = TLBF_SB_WELD;
        if (j->type != TLBF_JOINT_WELD) {
            tlbf_sb_transform X_FM;
            joint_X_FM(j, qdef, &X_FM);
            transform_mul(&out->X_PF, &X_FM, &out->X_PF);
        }
        return 0;
    }
    if (n_locked == 0 && j->type != TLBF_JOINT_CUSTOM) {
        static const tlbf_sb_joint_type map[] = {TLBF_SB_WELD,   TLBF_SB_PIN,  TLBF_SB_UNIVERSAL,
                                                 TLBF_SB_GIMBAL, TLBF_SB_BALL, TLBF_SB_FREE};
        out->type = map[j->type];
        for (int k = 0; k < j->n_coords; ++k)
            mob_desc[(*n_mob)++] = j->coords[k];
        return 0;
    }
    if (j->type == TLBF_JOINT_BALL || j->type == TLBF_JOINT_FREE)
        return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                              "%s:%d: joint '%s': a %s joint with only some coordinates locked "
                              "is not supported (lock all or none, or use a custom joint)",
                              src_name(d), j->loc.line, j->name,
                              j->type == TLBF_JOINT_BALL ? "ball" : "free");

    /* Function-based joint: CUSTOM, or PIN/UNIVERSAL/GIMBAL with some locked
     * coordinates (their x/y/z rotations are the same body-fixed sequence). */
    tlbf_sb_axis *ax = out->axes;
    int unused[6] = {0};
    for (int k = 0; k < j->n_coords; ++k)
        if (sys->coord_kind[j->coords[k]] == COORD_SYSTEM ||
            sys->coord_kind[j->coords[k]] == COORD_KINEMATIC)
            mob_desc[(*n_mob)++] = j->coords[k];
    int used_mob[6] = {0};

    if (j->type == TLBF_JOINT_CUSTOM) {
        for (int a = 0; a < 6; ++a) {
            const tlbf_axis_desc *da = &j->axes[a];
            memcpy(ax[a].axis, da->axis, sizeof ax[a].axis);
            int fixed[6] = {0};
            double val[6] = {0};
            for (int k = 0; k < da->n_coords; ++k) {
                int c = da->coords[k];
                if (c < 0 || c >= d->n_coords)
                    return tlbf_error_set(err, TLBF_EINVAL, "joint '%s': axis %d names coordinate %d",
                                          j->name, a, c);
                if (sys->coord_kind[c] == COORD_LOCKED) {
                    fixed[k] = 1;
                    val[k] = qdef[c];
                } else {
                    int m = -1;
                    for (int q = 0; q < *n_mob; ++q)
                        if (mob_desc[q] == c)
                            m = q;
                    if (m < 0)
                        return tlbf_error_set(
                            err, TLBF_EUNSUPPORTED,
                            "%s:%d: joint '%s': its %s axis %d is driven by coordinate '%s' of "
                            "joint '%s'; an axis driven by another joint's coordinate is not "
                            "supported (express it as a coordinate of this joint plus a coupling)",
                            src_name(d), j->loc.line, j->name, a < 3 ? "rotation" : "translation",
                            a < 3 ? a + 1 : a - 2, d->coords[c].name,
                            d->joints[d->coords[c].joint].name);
                }
            }
            if (da->n_coords == 0 && (da->function.type == TLBF_FN_CONSTANT && !da->function.c)) {
                /* an empty function slot: constant 0 */
                unused[a] = 1;
                ax[a].function = NULL;
                continue;
            }
            int free_pos[6], nf = 0;
            char what[256];
            snprintf(what, sizeof what, "joint '%s' axis %d", j->name, a);
            int rc = fold_function(&da->function, da->n_coords, fixed, val, &fn[a], free_pos, &nf,
                                   what, err);
            if (rc)
                return rc;
            ax[a].function = &fn[a];
            ax[a].n_args = nf;
            for (int k = 0; k < nf; ++k) {
                int c = da->coords[free_pos[k]];
                for (int q = 0; q < *n_mob; ++q)
                    if (mob_desc[q] == c) {
                        ax[a].args[k] = q;
                        used_mob[q] = 1;
                    }
            }
            if (nf == 0 && tlbf_function_value(&fn[a], NULL) == 0.0)
                unused[a] = 1;
        }
    } else {
        /* PIN (z), UNIVERSAL (x, y), GIMBAL (x, y, z), some locked */
        int slots[3], ns = 0;
        if (j->type == TLBF_JOINT_PIN)
            slots[ns++] = 2;
        else {
            ns = j->type == TLBF_JOINT_UNIVERSAL ? 2 : 3;
            for (int k = 0; k < ns; ++k)
                slots[k] = k;
        }
        for (int a = 0; a < 6; ++a) {
            memset(ax[a].axis, 0, sizeof ax[a].axis);
            ax[a].axis[a % 3] = 1.0;
            ax[a].function = NULL;
            unused[a] = 1;
        }
        for (int k = 0; k < ns; ++k) {
            int a = slots[k], c = j->coords[k];
            int rc;
            if (sys->coord_kind[c] == COORD_LOCKED) {
                rc = tlbf_function_make_constant(&fn[a], qdef[c], err);
                ax[a].n_args = 0;
                unused[a] = qdef[c] == 0.0;
            } else {
                double one = 1.0;
                rc = tlbf_function_make_linear(&fn[a], 1, &one, 0.0, err);
                ax[a].n_args = 1;
                for (int q = 0; q < *n_mob; ++q)
                    if (mob_desc[q] == c) {
                        ax[a].args[0] = q;
                        used_mob[q] = 1;
                    }
                unused[a] = 0;
            }
            if (rc)
                return rc;
            ax[a].function = &fn[a];
        }
        /* Simbody composes R(f0,a0) R(f1,a1) R(f2,a2): with slots x, y, z in
         * that order this is the body-fixed sequence of the original joint. */
    }
    for (int q = 0; q < *n_mob; ++q)
        if (!used_mob[q])
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "%s:%d: joint '%s': coordinate '%s' drives none of its axes "
                                  "(it would be a mobility without motion)",
                                  src_name(d), j->loc.line, j->name, d->coords[mob_desc[q]].name);
    for (int a = 0; a < 6; ++a) {
        double k[3];
        if (normalize3(ax[a].axis, k)) {
            if (!unused[a])
                return tlbf_error_set(err, TLBF_EINVAL, "joint '%s': axis %d has zero length",
                                      j->name, a);
            memset(ax[a].axis, 0, sizeof ax[a].axis);
            ax[a].axis[a % 3] = 1.0;
        } else {
            memcpy(ax[a].axis, k, sizeof k);
        }
    }
    int rc = repair_axes(ax, unused, 0, j->name, err);
    if (!rc)
        rc = repair_axes(ax, unused, 3, j->name, err);
    if (rc)
        return rc;

    if (*n_mob == 0) {
        /* every coordinate locked: a weld at the composed transform */
        tlbf_sb_transform X_FM;
        joint_X_FM(j, qdef, &X_FM);
        out->type = TLBF_SB_WELD;
        transform_mul(&out->X_PF, &X_FM, &out->X_PF);
        memset(out->axes, 0, sizeof out->axes);
        return 0;
    }
    out->type = TLBF_SB_FUNCTION;
    out->n_mobilities = *n_mob;
    return 0;
}

/* Topological order of the couplings for assembly (independents first). */
static int order_couplings(tlbf_system *sys, tlbf_error *err)
{
    const tlbf_model_desc *d = &sys->desc;
    int nc = d->n_couplings;
    int *mark = calloc((size_t)nc + 1, sizeof *mark);
    int *stack = malloc(((size_t)nc + 1) * sizeof *stack);
    int *pos = malloc(((size_t)nc + 1) * sizeof *pos);
    sys->assemble_order = malloc(((size_t)nc + 1) * sizeof *sys->assemble_order);
    if (!mark || !stack || !pos || !sys->assemble_order) {
        free(mark), free(stack), free(pos);
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory ordering couplings");
    }
    sys->n_assemble = 0;
    int rc = 0;
    /* iterative DFS: mark 1 = on stack, 2 = done */
    for (int c0 = 0; c0 < nc && !rc; ++c0) {
        const tlbf_coupling_desc *c = &d->couplings[c0];
        if (!c->active || sys->coord_kind[c->dependent] == COORD_LOCKED || mark[c0])
            continue;
        int top = 0;
        stack[top] = c0;
        pos[top] = 0;
        mark[c0] = 1;
        while (top >= 0 && !rc) {
            int ci = stack[top];
            const tlbf_coupling_desc *cc = &d->couplings[ci];
            if (pos[top] < cc->n_independent) {
                int dep = sys->coupling_of[cc->independent[pos[top]++]];
                if (dep < 0 || mark[dep] == 2)
                    continue;
                if (mark[dep] == 1) {
                    rc = tlbf_error_set(err, TLBF_EINVAL,
                                        "%s:%d: coupling '%s' is part of a cycle of couplings "
                                        "(a coordinate depends on itself)",
                                        src_name(d), cc->loc.line, cc->name);
                    break;
                }
                mark[dep] = 1;
                stack[++top] = dep;
                pos[top] = 0;
            } else {
                mark[ci] = 2;
                sys->assemble_order[sys->n_assemble++] = ci;
                --top;
            }
        }
    }
    free(mark);
    free(stack);
    free(pos);
    return rc;
}

static int alloc_arrays(tlbf_system *sys)
{
    const tlbf_model_desc *d = &sys->desc;
    size_t nq = (size_t)d->n_coords + 1, nb = (size_t)d->n_bodies + 1;
    sys->sys_to_desc = calloc(nq, sizeof(int));
    sys->desc_to_sys = calloc(nq, sizeof(int));
    sys->sys_to_sb = calloc(nq, sizeof(int));
    sys->coord_kind = calloc(nq, sizeof(int));
    sys->coupling_of = calloc(nq, sizeof(int));
    sys->body_to_sb = calloc(nb, sizeof(int));
    sys->body_joint = calloc(nb, sizeof(int));
    sys->row_coupling = calloc((size_t)d->n_couplings + 1, sizeof(int));
    return sys->sys_to_desc && sys->desc_to_sys && sys->sys_to_sb && sys->coord_kind &&
                   sys->coupling_of && sys->body_to_sb && sys->body_joint && sys->row_coupling
               ? 0
               : TLBF_ENOMEM;
}

/* Decide which massless bodies are kinematic-only (see the file comment) and
 * reject any other massless body that moves. order[] is the topological order. */
static int classify_bodies(tlbf_system *sys, const int *order, int n_order, tlbf_error *err)
{
    const tlbf_model_desc *d = &sys->desc;
    int nb = d->n_bodies;
    int *cand = calloc((size_t)nb + 1, sizeof *cand);
    int *moves = calloc((size_t)nb + 1, sizeof *moves);
    if (!cand || !moves) {
        free(cand), free(moves);
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    }
    for (int b = 1; b < nb; ++b)
        cand[b] = 1;
    /* bottom-up: cand[b] = massless, every unlocked mobility coupled-dependent,
     * every child a candidate */
    for (int k = n_order - 1; k >= 0; --k) {
        int ji = order[k];
        const tlbf_joint_desc *j = &d->joints[ji];
        int b = j->child;
        if (d->bodies[b].mass >= MASSLESS)
            cand[b] = 0;
        for (int c = 0; c < j->n_coords; ++c) {
            int q = j->coords[c];
            if (sys->coord_kind[q] == COORD_LOCKED)
                continue;
            moves[b] = 1;
            if (sys->coupling_of[q] < 0)
                cand[b] = 0;
        }
        if (!cand[b] && j->parent > 0)
            cand[j->parent] = 0;
    }
    int rc = 0;
    for (int k = 0; k < n_order; ++k) {
        const tlbf_joint_desc *j = &sys->desc.joints[order[k]];
        int b = j->child;
        int omit = cand[b] && (moves[b] || sys->body_to_sb[j->parent] < 0);
        sys->body_to_sb[b] = omit ? -1 : 0; /* real index filled while building */
        if (omit) {
            ++sys->n_kinematic;
            for (int c = 0; c < j->n_coords; ++c)
                if (sys->coord_kind[j->coords[c]] != COORD_LOCKED)
                    sys->coord_kind[j->coords[c]] = COORD_KINEMATIC;
        } else if (moves[b] && d->bodies[b].mass < MASSLESS && !rc) {
            rc = tlbf_error_set(err, TLBF_ENUMERIC,
                                "%s:%d: body '%s' has no mass but moves (joint '%s'): Simbody's "
                                "dynamics would be singular; give it a mass (e.g. 1e-4 kg as MoBL "
                                "does) or weld it (lock its coordinates)",
                                src_name(d), d->bodies[b].loc.line, d->bodies[b].name, j->name);
        }
    }
    free(cand);
    free(moves);
    return rc;
}

int tlbf_system_build(const tlbf_model_desc *d_in, tlbf_system **out, tlbf_error *err)
{
    if (!d_in || !out)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_system_build: NULL argument");
    *out = NULL;
    /* an axis driven by another joint's coordinate (OpenSim allows it) is not
     * supported: say so before validation calls it a bad index */
    for (int ji = 0; ji < d_in->n_joints; ++ji) {
        const tlbf_joint_desc *j = &d_in->joints[ji];
        if (j->type != TLBF_JOINT_CUSTOM)
            continue;
        for (int a = 0; a < 6; ++a)
            for (int k = 0; k < j->axes[a].n_coords && k < 6; ++k) {
                int c = j->axes[a].coords[k], mine = 0;
                for (int m = 0; m < j->n_coords && m < 6; ++m)
                    mine |= j->coords[m] == c;
                if (!mine && c >= 0 && c < d_in->n_coords && d_in->coords[c].joint != ji &&
                    d_in->coords[c].joint >= 0 && d_in->coords[c].joint < d_in->n_joints)
                    return tlbf_error_set(
                        err, TLBF_EUNSUPPORTED,
                        "%s:%d: joint '%s': its %s axis %d is driven by coordinate '%s' of joint "
                        "'%s'; an axis driven by another joint's coordinate is not supported "
                        "(give the joint its own coordinate and couple it)",
                        src_name(d_in), j->loc.line, j->name, a < 3 ? "rotation" : "translation",
                        a < 3 ? a + 1 : a - 2, d_in->coords[c].name,
                        d_in->joints[d_in->coords[c].joint].name);
            }
    }
    /* massless moving bodies are allowed here: the compiler applies its own
     * policy (kinematic-only bodies, else an error naming the body) */
    int rc = tlbf_model_desc_validate_ex(d_in, TLBF_VALIDATE_KINEMATIC, err);
    if (rc)
        return rc;
    tlbf_system *sys = calloc(1, sizeof *sys);
    if (!sys)
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    sys->conservative = 1;
    rc = tlbf_model_desc_copy(&sys->desc, d_in, err);
    if (rc) {
        free(sys);
        return rc;
    }
    const tlbf_model_desc *d = &sys->desc;
    int *order = NULL, *added = NULL;
    double *qdef = NULL;
    tlbf_sb_builder *b = NULL;
    if (alloc_arrays(sys)) {
        rc = tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
        goto fail;
    }
    order = malloc(((size_t)d->n_joints + 1) * sizeof *order);
    added = calloc((size_t)d->n_bodies + 1, sizeof *added);
    qdef = malloc(((size_t)d->n_coords + 1) * sizeof *qdef);
    if (!order || !added || !qdef) {
        rc = tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
        goto fail;
    }

    /* 1. coordinates: locked or not, and who couples them */
    for (int i = 0; i < d->n_coords; ++i) {
        sys->coord_kind[i] = d->coords[i].locked ? COORD_LOCKED : COORD_SYSTEM;
        sys->coupling_of[i] = -1;
        qdef[i] = d->coords[i].default_value;
    }
    for (int c = 0; c < d->n_couplings; ++c) {
        const tlbf_coupling_desc *cp = &d->couplings[c];
        if (!cp->active)
            continue;
        if (sys->coord_kind[cp->dependent] == COORD_LOCKED) {
            add_note(sys,
                     "%s:%d: coupling '%s' dropped: its dependent coordinate '%s' is locked",
                     src_name(d), cp->loc.line, cp->name, d->coords[cp->dependent].name);
            continue;
        }
        if (sys->coupling_of[cp->dependent] >= 0) {
            rc = tlbf_error_set(err, TLBF_EINVAL,
                                "%s:%d: coordinate '%s' is the dependent of two couplings ('%s' "
                                "and '%s')",
                                src_name(d), cp->loc.line, d->coords[cp->dependent].name,
                                d->couplings[sys->coupling_of[cp->dependent]].name, cp->name);
            goto fail;
        }
        sys->coupling_of[cp->dependent] = c;
    }
    /* locked dependents keep their default values; locked independents are
     * constants: default values computed through the couplings is not done,
     * a locked coordinate is held exactly at default_value (OpenSim's rule). */

    /* 2. topological order of the joints from ground */
    for (int b0 = 0; b0 < d->n_bodies; ++b0)
        sys->body_joint[b0] = -1;
    for (int ji = 0; ji < d->n_joints; ++ji)
        sys->body_joint[d->joints[ji].child] = ji;
    int n_order = 0;
    added[0] = 1;
    for (int progress = 1; progress;) {
        progress = 0;
        for (int ji = 0; ji < d->n_joints; ++ji) {
            const tlbf_joint_desc *j = &d->joints[ji];
            if (!added[j->child] && added[j->parent]) {
                added[j->child] = 1;
                order[n_order++] = ji;
                progress = 1;
            }
        }
    }
    if (n_order != d->n_bodies - 1) {
        rc = tlbf_error_set(err, TLBF_EINVAL,
                            "%s: %d of %d bodies are not connected to ground by joints",
                            src_name(d), d->n_bodies - 1 - n_order, d->n_bodies - 1);
        goto fail;
    }
    rc = classify_bodies(sys, order, n_order, err);
    if (rc)
        goto fail;
    if (sys->n_kinematic) {
        char list[600] = "";
        size_t len = 0;
        int shown = 0;
        for (int bb = 1; bb < d->n_bodies; ++bb)
            if (sys->body_to_sb[bb] < 0 && len < sizeof list - 40) {
                len += (size_t)snprintf(list + len, sizeof list - len, "%s%s", shown ? ", " : "",
                                        d->bodies[bb].name);
                ++shown;
            }
        if (shown < sys->n_kinematic)
            snprintf(list + len, sizeof list - len, ", ...");
        add_note(sys,
                 "%s: %d massless bodies whose motion is fully prescribed by couplings are "
                 "kinematic-only (left out of the dynamics, poses still available): %s",
                 src_name(d), sys->n_kinematic, list);
    }
    rc = order_couplings(sys, err);
    if (rc)
        goto fail;
    /* default values of kinematic/dependent coordinates through the couplings */
    for (int k = 0; k < sys->n_assemble; ++k) {
        const tlbf_coupling_desc *cp = &d->couplings[sys->assemble_order[k]];
        double x[6];
        for (int a = 0; a < cp->n_independent; ++a)
            x[a] = qdef[cp->independent[a]];
        if (sys->coord_kind[cp->dependent] == COORD_KINEMATIC)
            qdef[cp->dependent] = tlbf_function_value(&cp->function, x);
    }

    /* 3. bodies and joints */
    rc = tlbf_sb_builder_create(d->gravity, &b, err);
    if (rc)
        goto fail;
    sys->body_to_sb[0] = 0;
    for (int i = 0; i < d->n_coords; ++i)
        sys->desc_to_sys[i] = -1;
    int *desc_to_sbq = malloc(((size_t)d->n_coords + 1) * sizeof *desc_to_sbq);
    if (!desc_to_sbq) {
        rc = tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
        goto fail;
    }
    for (int i = 0; i < d->n_coords; ++i)
        desc_to_sbq[i] = -1;
    for (int k = 0; k < n_order && !rc; ++k) {
        int ji = order[k];
        const tlbf_joint_desc *j = &d->joints[ji];
        int child = j->child;
        if (sys->body_to_sb[child] < 0)
            continue;
        tlbf_sb_joint sj;
        int n_mob = 0, mob_desc[6];
        tlbf_function fn[6];
        memset(fn, 0, sizeof fn);
        rc = compile_joint(sys, ji, qdef, &sj, &n_mob, mob_desc, fn, err);
        if (!rc) {
            const tlbf_body_desc *bd = &d->bodies[child];
            int bi = 0, first_q = 0;
            rc = tlbf_sb_add_body(b, bd->name, bd->mass, bd->mass_center, bd->inertia,
                                  sys->body_to_sb[j->parent], &sj, &bi, &first_q, err);
            if (rc)
                tlbf_error_prefix(err, "%s:%d: body '%s' (joint '%s'): ", src_name(d), bd->loc.line,
                                  bd->name, j->name);
            sys->body_to_sb[child] = bi;
            for (int m = 0; m < n_mob; ++m)
                desc_to_sbq[mob_desc[m]] = first_q + m;
        }
        for (int a = 0; a < 6; ++a)
            tlbf_function_free(&fn[a]);
    }
    if (rc) {
        free(desc_to_sbq);
        goto fail;
    }

    /* system order: unlocked, not kinematic-only, in description order */
    sys->n = 0;
    for (int i = 0; i < d->n_coords; ++i) {
        if (sys->coord_kind[i] != COORD_SYSTEM)
            continue;
        if (desc_to_sbq[i] < 0) {
            rc = tlbf_error_set(err, TLBF_EINVAL,
                                "%s:%d: coordinate '%s' is not a mobility of its joint '%s'",
                                src_name(d), d->coords[i].loc.line, d->coords[i].name,
                                d->joints[d->coords[i].joint].name);
            free(desc_to_sbq);
            goto fail;
        }
        sys->desc_to_sys[i] = sys->n;
        sys->sys_to_desc[sys->n] = i;
        sys->sys_to_sb[sys->n] = desc_to_sbq[i];
        ++sys->n;
    }

    /* 4. couplings, in description order */
    sys->nc = 0;
    for (int c = 0; c < d->n_couplings && !rc; ++c) {
        const tlbf_coupling_desc *cp = &d->couplings[c];
        if (!cp->active || sys->coord_kind[cp->dependent] != COORD_SYSTEM)
            continue;
        int fixed[6] = {0}, free_pos[6], nf = 0, ind[6];
        double val[6] = {0};
        for (int a = 0; a < cp->n_independent; ++a) {
            int q = cp->independent[a];
            if (sys->coord_kind[q] == COORD_LOCKED) {
                fixed[a] = 1;
                val[a] = qdef[q];
            } else if (sys->coord_kind[q] == COORD_KINEMATIC) {
                rc = tlbf_error_set(err, TLBF_EUNSUPPORTED,
                                    "%s:%d: coupling '%s': its independent coordinate '%s' belongs "
                                    "to a kinematic-only (massless) body",
                                    src_name(d), cp->loc.line, cp->name, d->coords[q].name);
                break;
            }
        }
        if (rc)
            break;
        tlbf_function f;
        char what[256];
        snprintf(what, sizeof what, "coupling '%s'", cp->name);
        rc = fold_function(&cp->function, cp->n_independent, fixed, val, &f, free_pos, &nf, what,
                           err);
        if (rc)
            break;
        for (int a = 0; a < nf; ++a)
            ind[a] = desc_to_sbq[cp->independent[free_pos[a]]];
        rc = tlbf_sb_add_coupling(b, desc_to_sbq[cp->dependent], nf, ind, &f, err);
        if (rc)
            tlbf_error_prefix(err, "%s:%d: coupling '%s': ", src_name(d), cp->loc.line, cp->name);
        for (int a = 0; a < cp->n_independent; ++a)
            if (fixed[a])
                add_note(sys, "%s:%d: coupling '%s': locked independent coordinate '%s' held at %g",
                         src_name(d), cp->loc.line, cp->name, d->coords[cp->independent[a]].name,
                         val[a]);
        tlbf_function_free(&f);
        sys->row_coupling[sys->nc++] = c;
    }
    free(desc_to_sbq);
    if (rc)
        goto fail;

    /* 5. build */
    rc = tlbf_sb_build(b, &sys->sb, err);
    b = NULL;
    if (rc) {
        tlbf_error_prefix(err, "%s: ", src_name(d));
        goto fail;
    }
    if (tlbf_sb_nq(sys->sb) != sys->n || tlbf_sb_nu(sys->sb) != sys->n ||
        tlbf_sb_nconstraints(sys->sb) != sys->nc) {
        rc = tlbf_error_set(err, TLBF_ESIMBODY,
                            "%s: compiled system has nq %d, nu %d, %d constraint rows; expected "
                            "%d, %d, %d",
                            src_name(d), tlbf_sb_nq(sys->sb), tlbf_sb_nu(sys->sb),
                            tlbf_sb_nconstraints(sys->sb), sys->n, sys->n, sys->nc);
        goto fail;
    }
    free(order);
    free(added);
    free(qdef);
    *out = sys;
    return 0;

fail:
    tlbf_sb_builder_free(b);
    free(order);
    free(added);
    free(qdef);
    tlbf_system_free(sys);
    return rc ? rc : TLBF_EINVAL;
}

/* ----------------------------------------------------------------- accessors */

const tlbf_model_desc *tlbf_system_desc(const tlbf_system *sys) { return &sys->desc; }
const tlbf_sb_model *tlbf_system_sb(const tlbf_system *sys) { return sys->sb; }
int tlbf_system_n(const tlbf_system *sys) { return sys->n; }
int tlbf_system_nc(const tlbf_system *sys) { return sys->nc; }
int tlbf_system_is_conservative(const tlbf_system *sys) { return sys->conservative; }
const tlbf_notes *tlbf_system_notes(const tlbf_system *sys) { return &sys->notes; }
int tlbf_system_n_kinematic_bodies(const tlbf_system *sys) { return sys->n_kinematic; }

int tlbf_system_coordinate_desc(const tlbf_system *sys, int i)
{
    return i >= 0 && i < sys->n ? sys->sys_to_desc[i] : -1;
}

int tlbf_system_coordinate_of_desc(const tlbf_system *sys, int desc_index)
{
    return desc_index >= 0 && desc_index < sys->desc.n_coords ? sys->desc_to_sys[desc_index] : -1;
}

int tlbf_system_find_coordinate(const tlbf_system *sys, const char *name)
{
    return tlbf_system_coordinate_of_desc(sys, tlbf_model_find_coordinate(&sys->desc, name));
}

const char *tlbf_system_coordinate_name(const tlbf_system *sys, int i)
{
    return i >= 0 && i < sys->n ? sys->desc.coords[sys->sys_to_desc[i]].name : NULL;
}

int tlbf_system_coordinate_is_dependent(const tlbf_system *sys, int i)
{
    return i >= 0 && i < sys->n && sys->coupling_of[sys->sys_to_desc[i]] >= 0;
}

int tlbf_system_constraint_coupling(const tlbf_system *sys, int row)
{
    return row >= 0 && row < sys->nc ? sys->row_coupling[row] : -1;
}

int tlbf_system_body_is_kinematic(const tlbf_system *sys, int body)
{
    return body > 0 && body < sys->desc.n_bodies && sys->body_to_sb[body] < 0;
}

/* ------------------------------------------------------------------- states */

static int state_alloc(const tlbf_system *sys, tlbf_state **st, tlbf_error *err)
{
    tlbf_state *s = calloc(1, sizeof *s);
    size_t n = (size_t)sys->n, nc = (size_t)sys->nc, nd = (size_t)sys->desc.n_coords + 1;
    if (s) {
        s->qd = calloc(nd, sizeof(double));
        s->ud = calloc(nd, sizeof(double));
        s->w = calloc(12 * n + n * n + nc * n + nc + 8, sizeof(double));
        s->v = calloc(n + 1, sizeof(double));
        s->D = calloc((nd + 1) * (n + 1), sizeof(double));
        s->J6 = calloc(6 * n + 6, sizeof(double));
    }
    if (!s || !s->qd || !s->ud || !s->w || !s->v || !s->D || !s->J6) {
        if (s) {
            free(s->qd), free(s->ud), free(s->w), free(s->v), free(s->D), free(s->J6);
            free(s);
        }
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory allocating a state");
    }
    *st = s;
    return 0;
}

void tlbf_state_free(tlbf_state *st)
{
    if (!st)
        return;
    if (st->owns_sb)
        tlbf_sb_state_free(st->sb);
    free(st->qd);
    free(st->ud);
    free(st->w);
    free(st->v);
    free(st->D);
    free(st->J6);
    free(st);
}

int tlbf_state_create(const tlbf_system *sys, tlbf_state **st, tlbf_error *err)
{
    if (!sys || !st)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_state_create: NULL argument");
    *st = NULL;
    tlbf_state *s = NULL;
    int rc = state_alloc(sys, &s, err);
    if (rc)
        return rc;
    rc = tlbf_sb_state_create(sys->sb, &s->sb, err);
    if (rc) {
        tlbf_state_free(s);
        return rc;
    }
    s->owns_sb = 1;
    double *q = s->v;
    for (int i = 0; i < sys->n; ++i)
        q[i] = sys->desc.coords[sys->sys_to_desc[i]].default_value;
    rc = tlbf_state_set_q(sys, s, q, err);
    for (int i = 0; !rc && i < sys->n; ++i)
        q[i] = sys->desc.coords[sys->sys_to_desc[i]].default_speed;
    if (!rc)
        rc = tlbf_state_set_u(sys, s, q, err);
    if (!rc)
        rc = tlbf_state_assemble(sys, s, err);
    if (rc) {
        tlbf_state_free(s);
        return rc;
    }
    *st = s;
    return 0;
}

int tlbf_state_copy(const tlbf_system *sys, const tlbf_state *src, tlbf_state *dst, tlbf_error *err)
{
    if (!sys || !src || !dst)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_state_copy: NULL argument");
    tlbf_sb_state *copy = NULL;
    int rc = tlbf_sb_state_copy(sys->sb, src->sb, &copy, err);
    if (rc)
        return rc;
    if (dst->owns_sb)
        tlbf_sb_state_free(dst->sb);
    dst->sb = copy;
    dst->owns_sb = 1;
    return 0;
}

/* Create a copy of src (convenience for callers that need a fresh state). */
int tlbf_state_clone(const tlbf_system *sys, const tlbf_state *src, tlbf_state **dst,
                     tlbf_error *err)
{
    tlbf_state *s = NULL;
    int rc = state_alloc(sys, &s, err);
    if (rc)
        return rc;
    rc = tlbf_sb_state_copy(sys->sb, src->sb, &s->sb, err);
    if (rc) {
        tlbf_state_free(s);
        return rc;
    }
    s->owns_sb = 1;
    *dst = s;
    return 0;
}

int tlbf_state_set_q(const tlbf_system *sys, tlbf_state *st, const double *q, tlbf_error *err)
{
    if (!tlbf_all_finite(q, (size_t)sys->n))
        return tlbf_error_set(err, TLBF_ENUMERIC, "tlbf_state_set_q: q has NaN or Inf entries");
    for (int i = 0; i < sys->n; ++i)
        st->w[sys->sys_to_sb[i]] = q[i];
    return tlbf_sb_set_q(sys->sb, st->sb, st->w, err);
}

int tlbf_state_set_u(const tlbf_system *sys, tlbf_state *st, const double *u, tlbf_error *err)
{
    if (!tlbf_all_finite(u, (size_t)sys->n))
        return tlbf_error_set(err, TLBF_ENUMERIC, "tlbf_state_set_u: u has NaN or Inf entries");
    for (int i = 0; i < sys->n; ++i)
        st->w[sys->sys_to_sb[i]] = u[i];
    return tlbf_sb_set_u(sys->sb, st->sb, st->w, err);
}

int tlbf_state_set_time(const tlbf_system *sys, tlbf_state *st, double t, tlbf_error *err)
{
    return tlbf_sb_set_time(sys->sb, st->sb, t, err);
}

void tlbf_state_get_q(const tlbf_system *sys, const tlbf_state *st, double *q)
{
    tlbf_sb_get_q(sys->sb, st->sb, st->w);
    for (int i = 0; i < sys->n; ++i)
        q[i] = st->w[sys->sys_to_sb[i]];
}

void tlbf_state_get_u(const tlbf_system *sys, const tlbf_state *st, double *u)
{
    tlbf_sb_get_u(sys->sb, st->sb, st->w);
    for (int i = 0; i < sys->n; ++i)
        u[i] = st->w[sys->sys_to_sb[i]];
}

double tlbf_state_get_time(const tlbf_system *sys, const tlbf_state *st)
{
    return tlbf_sb_get_time(sys->sb, st->sb);
}

/* Fill st->qd/ud (every description coordinate) from the state's system
 * coordinates: locked at default (speed 0), coupled dependents from their
 * couplings in dependency order when `all_dependents`, otherwise only the
 * kinematic-only ones. */
static void fill_desc(const tlbf_system *sys, tlbf_state *st, int all_dependents)
{
    const tlbf_model_desc *d = &sys->desc;
    tlbf_sb_get_q(sys->sb, st->sb, st->w);
    tlbf_sb_get_u(sys->sb, st->sb, st->w + sys->n);
    for (int i = 0; i < d->n_coords; ++i) {
        int si = sys->desc_to_sys[i];
        if (si >= 0) {
            st->qd[i] = st->w[sys->sys_to_sb[si]];
            st->ud[i] = st->w[sys->n + sys->sys_to_sb[si]];
        } else {
            st->qd[i] = d->coords[i].default_value;
            st->ud[i] = 0.0;
        }
    }
    for (int k = 0; k < sys->n_assemble; ++k) {
        const tlbf_coupling_desc *cp = &d->couplings[sys->assemble_order[k]];
        if (!all_dependents && sys->coord_kind[cp->dependent] != COORD_KINEMATIC)
            continue;
        double x[6];
        for (int a = 0; a < cp->n_independent; ++a)
            x[a] = st->qd[cp->independent[a]];
        st->qd[cp->dependent] = tlbf_function_value(&cp->function, x);
        double ud = 0.0;
        for (int a = 0; a < cp->n_independent; ++a) {
            double ui = st->ud[cp->independent[a]];
            if (ui != 0.0)
                ud += tlbf_function_derivative(&cp->function, x, 1, &a) * ui;
        }
        st->ud[cp->dependent] = ud;
    }
}

int tlbf_state_assemble(const tlbf_system *sys, tlbf_state *st, tlbf_error *err)
{
    fill_desc(sys, st, 1);
    double *q = st->w, *u = st->w + sys->n;
    for (int i = 0; i < sys->n; ++i) {
        q[sys->sys_to_sb[i]] = st->qd[sys->sys_to_desc[i]];
        u[sys->sys_to_sb[i]] = st->ud[sys->sys_to_desc[i]];
    }
    if (!tlbf_all_finite(q, 2 * (size_t)sys->n))
        return tlbf_error_set(err, TLBF_ENUMERIC,
                              "tlbf_state_assemble: a coupling function gave NaN or Inf");
    int rc = tlbf_sb_set_q(sys->sb, st->sb, q, err);
    if (!rc)
        rc = tlbf_sb_set_u(sys->sb, st->sb, u, err);
    return rc;
}

int tlbf_state_desc_q(const tlbf_system *sys, tlbf_state *st, double *q_desc, double *u_desc)
{
    fill_desc(sys, st, 0);
    size_t nd = (size_t)sys->desc.n_coords;
    if (q_desc)
        memcpy(q_desc, st->qd, nd * sizeof *q_desc);
    if (u_desc)
        memcpy(u_desc, st->ud, nd * sizeof *u_desc);
    return 0;
}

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
    double *Ms = st->w + 6 * (size_t)n;
    int rc = tlbf_sb_mass_matrix(sys->sb, st->sb, Ms, err);
    if (rc)
        return rc;
    for (int j = 0; j < n; ++j) {
        const double *col = Ms + (size_t)sys->sys_to_sb[j] * n;
        for (int i = 0; i < n; ++i)
            M[i + (size_t)j * n] = col[sys->sys_to_sb[i]];
    }
    return 0;
}

int tlbf_coriolis(const tlbf_system *sys, tlbf_state *st, double *b, tlbf_error *err)
{
    int rc = tlbf_sb_coriolis(sys->sb, st->sb, st->w, err);
    if (!rc)
        vec_from_sb(sys, st->w, b);
    return rc;
}

int tlbf_gravity(const tlbf_system *sys, tlbf_state *st, double *g, tlbf_error *err)
{
    int rc = tlbf_sb_gravity(sys->sb, st->sb, st->w, err);
    if (!rc)
        vec_from_sb(sys, st->w, g);
    return rc;
}

int tlbf_constraint_errors(const tlbf_system *sys, tlbf_state *st, double *phi, tlbf_error *err)
{
    return sys->nc ? tlbf_sb_constraint_errors(sys->sb, st->sb, phi, err) : 0;
}

int tlbf_constraint_jacobian(const tlbf_system *sys, tlbf_state *st, double *Phi, tlbf_error *err)
{
    if (!sys->nc)
        return 0;
    double *P = st->w + 6 * (size_t)sys->n;
    int rc = tlbf_sb_constraint_jacobian(sys->sb, st->sb, P, err);
    if (!rc)
        cols_from_sb(sys, sys->nc, P, Phi);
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
    double *ts = st->w, *us = st->w + n;
    for (int i = 0; i < n; ++i)
        ts[sys->sys_to_sb[i]] = tau ? tau[i] : 0.0;
    int rc = tlbf_sb_forward_dynamics(sys->sb, st->sb, ts, udot ? us : NULL, sys->nc ? lambda : NULL,
                                      err);
    if (!rc && udot)
        vec_from_sb(sys, us, udot);
    return rc;
}

int tlbf_inverse_dynamics(const tlbf_system *sys, tlbf_state *st, const double *udot, double *tau,
                          tlbf_error *err)
{
    int n = sys->n;
    double *as = st->w, *ts = st->w + n;
    for (int i = 0; i < n; ++i)
        as[sys->sys_to_sb[i]] = udot[i];
    int rc = tlbf_sb_inverse_dynamics(sys->sb, st->sb, as, ts, err);
    if (!rc)
        vec_from_sb(sys, ts, tau);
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
typedef struct axis_eval {
    double dir[3];
    double value;
    int n;
    int coord[6];
    double dvalue[6];
} axis_eval;

static void joint_axes(const tlbf_joint_desc *j, const double *qd, axis_eval ax[6])
{
    memset(ax, 0, 6 * sizeof *ax);
    for (int a = 0; a < 6; ++a)
        ax[a].dir[a % 3] = 1.0;
    if (j->type == TLBF_JOINT_CUSTOM) {
        for (int a = 0; a < 6; ++a) {
            const tlbf_axis_desc *da = &j->axes[a];
            double k[3];
            if (!normalize3(da->axis, k))
                memcpy(ax[a].dir, k, sizeof k);
            if (da->function.type == TLBF_FN_CONSTANT && !da->function.c)
                continue;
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
static void fill_D(const tlbf_system *sys, tlbf_state *st)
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
        if (sys->coord_kind[cp->dependent] != COORD_KINEMATIC)
            continue;
        double x[6];
        for (int a = 0; a < cp->n_independent; ++a)
            x[a] = st->qd[cp->independent[a]];
        for (int i = 0; i < n; ++i)
            st->D[cp->dependent + (size_t)nd * i] = 0.0;
        for (int a = 0; a < cp->n_independent; ++a) {
            double df = tlbf_function_derivative(&cp->function, x, 1, &a);
            for (int i = 0; i < n; ++i)
                st->D[cp->dependent + (size_t)nd * i] += df * st->D[cp->independent[a] + (size_t)nd * i];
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
    int chain[64], nch = 0;
    for (int b = body; b > 0 && sys->body_to_sb[b] < 0; b = d->joints[sys->body_joint[b]].parent) {
        if (nch == 64)
            return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                                  "body '%s': more than 64 nested kinematic-only bodies",
                                  d->bodies[body].name);
        chain[nch++] = b;
    }
    int anc = d->joints[sys->body_joint[chain[nch - 1]]].parent;
    fill_desc(sys, st, 0);
    fill_D(sys, st);
    /* poses down the chain: F_l and M_l frames in ground */
    tlbf_sb_transform XA, X, XF[64], XM[64];
    int rc = tlbf_sb_body_pose(sys->sb, st->sb, sys->body_to_sb[anc], &XA, err);
    if (rc)
        return rc;
    X = XA;
    for (int l = nch - 1; l >= 0; --l) {
        const tlbf_joint_desc *j = &d->joints[sys->body_joint[chain[l]]];
        tlbf_sb_transform T, XMB;
        frame_to_transform(&j->in_parent, &T);
        transform_mul(&X, &T, &XF[l]);
        joint_X_FM(j, st->qd, &T);
        transform_mul(&XF[l], &T, &XM[l]);
        frame_to_transform(&j->in_child, &T);
        transform_inv(&T, &XMB);
        transform_mul(&XM[l], &XMB, &X);
    }
    double pG[3], sA[3], r[3];
    mat3_vec(X.R, station, pG);
    for (int k = 0; k < 3; ++k)
        pG[k] += X.p[k];
    for (int k = 0; k < 3; ++k)
        r[k] = pG[k] - XA.p[k];
    for (int k = 0; k < 3; ++k) /* sA = R_GA^T (pG - p_GA) */
        sA[k] = XA.R[3 * k] * r[0] + XA.R[3 * k + 1] * r[1] + XA.R[3 * k + 2] * r[2];
    double *Js = st->w + 6 * (size_t)n;
    rc = tlbf_sb_frame_jacobian(sys->sb, st->sb, sys->body_to_sb[anc], sA, Js, NULL, err);
    if (rc)
        return rc;
    cols_from_sb(sys, 6, Js, J);
    for (int l = nch - 1; l >= 0; --l) {
        const tlbf_joint_desc *j = &d->joints[sys->body_joint[chain[l]]];
        axis_eval ax[6];
        joint_axes(j, st->qd, ax);
        /* w_a in F */
        double w[3][3], R[9], Racc[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
        for (int a = 0; a < 3; ++a) {
            mat3_vec(Racc, ax[a].dir, w[a]);
            rotation_about(ax[a].dir, ax[a].value, R);
            mat3_mul(Racc, R, Racc);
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
                if (fd == 0.0)
                    continue;
                for (int k = 0; k < 3; ++k) {
                    if (a < 3)
                        om[k] += w[a][k] * fd;
                    else
                        pd[k] += ax[a].dir[k] * fd;
                }
            }
            double Om[3], V[3];
            mat3_vec(XF[l].R, om, Om);
            mat3_vec(XF[l].R, pd, V);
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
    if (rc)
        return rc;
    if (sys->body_to_sb[body] < 0) {
        if (Jdot_u)
            return no_kinematic_bias(sys, body, "tlbf_station_jacobian", err);
        if (!J)
            return 0;
        rc = kinematic_frame_jacobian(sys, st, body, station, st->J6, err);
        for (int i = 0; !rc && i < sys->n; ++i)
            memcpy(J + 3 * (size_t)i, st->J6 + 6 * (size_t)i + 3, 3 * sizeof *J);
        return rc;
    }
    double *Js = st->w + 6 * (size_t)sys->n;
    rc = tlbf_sb_station_jacobian(sys->sb, st->sb, sys->body_to_sb[body], station, J ? Js : NULL,
                                  Jdot_u, err);
    if (!rc && J)
        cols_from_sb(sys, 3, Js, J);
    return rc;
}

int tlbf_frame_jacobian(const tlbf_system *sys, tlbf_state *st, int body, const double station[3],
                        double *J, double *Jdot_u, tlbf_error *err)
{
    int rc = check_body(sys, body, "tlbf_frame_jacobian", 1, err);
    if (rc)
        return rc;
    if (sys->body_to_sb[body] < 0) {
        if (Jdot_u)
            return no_kinematic_bias(sys, body, "tlbf_frame_jacobian", err);
        return J ? kinematic_frame_jacobian(sys, st, body, station, J, err) : 0;
    }
    double *Js = st->w + 6 * (size_t)sys->n;
    rc = tlbf_sb_frame_jacobian(sys->sb, st->sb, sys->body_to_sb[body], station, J ? Js : NULL,
                                Jdot_u, err);
    if (!rc && J)
        cols_from_sb(sys, 6, Js, J);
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
    if (rc)
        return rc;
    frame_to_transform(&j->in_parent, &XPF);
    frame_to_transform(&j->in_child, &XBM);
    joint_X_FM(j, st->qd, &XFM);
    transform_inv(&XBM, &XMB);
    transform_mul(&XP, &XPF, X);
    transform_mul(X, &XFM, X);
    transform_mul(X, &XMB, X);
    return 0;
}

int tlbf_body_pose(const tlbf_system *sys, tlbf_state *st, int body, tlbf_sb_transform *X_GB,
                   tlbf_error *err)
{
    int rc = check_body(sys, body, "tlbf_body_pose", 1, err);
    if (rc)
        return rc;
    if (sys->body_to_sb[body] >= 0)
        return tlbf_sb_body_pose(sys->sb, st->sb, sys->body_to_sb[body], X_GB, err);
    fill_desc(sys, st, 0);
    return kinematic_pose(sys, st, body, X_GB, err);
}

int tlbf_station_position(const tlbf_system *sys, tlbf_state *st, int body, const double station[3],
                          double p[3], tlbf_error *err)
{
    int rc = check_body(sys, body, "tlbf_station_position", 1, err);
    if (rc)
        return rc;
    if (sys->body_to_sb[body] >= 0)
        return tlbf_sb_station_position(sys->sb, st->sb, sys->body_to_sb[body], station, p, err);
    tlbf_sb_transform X;
    rc = tlbf_body_pose(sys, st, body, &X, err);
    if (rc)
        return rc;
    mat3_vec(X.R, station, p);
    for (int i = 0; i < 3; ++i)
        p[i] += X.p[i];
    return 0;
}

int tlbf_energy(const tlbf_system *sys, tlbf_state *st, double *kinetic, double *potential,
                tlbf_error *err)
{
    return tlbf_sb_energy(sys->sb, st->sb, kinetic, potential, err);
}

/* -------------------------------------------------------------- integration */

struct tlbf_integrator {
    const tlbf_system *sys;
    tlbf_state *st;
    tlbf_sb_integrator *sb;
    tlbf_force_fn force;
    void *user;
    tlbf_state *view;   /* wraps the bridge's view; scratch owned */
    double *tau;        /* n, system order */
};

static int force_trampoline(void *user, const tlbf_sb_model *m, tlbf_sb_state *view, double *tau_sb)
{
    (void)m;
    tlbf_integrator *it = user;
    const tlbf_system *sys = it->sys;
    it->view->sb = view;
    memset(it->tau, 0, (size_t)sys->n * sizeof *it->tau);
    int rc = it->force(it->user, sys, it->view, it->tau);
    if (rc)
        return rc;
    for (int i = 0; i < sys->n; ++i)
        tau_sb[sys->sys_to_sb[i]] = it->tau[i];
    return 0;
}

void tlbf_integrator_free(tlbf_integrator *it)
{
    if (!it)
        return;
    tlbf_sb_integrator_free(it->sb);
    tlbf_state_free(it->view);
    free(it->tau);
    free(it);
}

int tlbf_integrator_create(const tlbf_system *sys, tlbf_state *st,
                           const tlbf_sb_integrator_options *opt, tlbf_force_fn force, void *user,
                           tlbf_integrator **out, tlbf_error *err)
{
    if (!sys || !st || !out)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_integrator_create: NULL argument");
    *out = NULL;
    tlbf_integrator *it = calloc(1, sizeof *it);
    if (!it)
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    it->sys = sys;
    it->st = st;
    it->force = force;
    it->user = user;
    int rc = 0;
    if (force) {
        it->tau = calloc((size_t)sys->n + 1, sizeof *it->tau);
        rc = it->tau ? state_alloc(sys, &it->view, err)
                     : tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    }
    if (!rc)
        rc = tlbf_sb_integrator_create(sys->sb, st->sb, opt, force ? force_trampoline : NULL,
                                       force ? it : NULL, &it->sb, err);
    if (rc) {
        tlbf_integrator_free(it);
        return rc;
    }
    *out = it;
    return 0;
}

int tlbf_integrator_step_to(tlbf_integrator *it, double t, tlbf_error *err)
{
    return tlbf_sb_integrator_step_to(it->sb, t, err);
}

void tlbf_integrator_stats(const tlbf_integrator *it, long *steps, long *evaluations)
{
    tlbf_sb_integrator_stats(it->sb, steps, evaluations);
}
