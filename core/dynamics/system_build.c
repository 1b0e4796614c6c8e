/* system_build.c - a model description compiled into a Simbody system through
 * the bridge's builder (tlbf_system_build; docs/system.md).
 *
 * Compilation, in order:
 *   1. validate the description (and its gravity) and copy it;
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
 * Simbody's articulated-body dynamics singular and is an error. */
#include "system_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------- function folding */

/* Specialize f(x_0..x_{n-1}) with the arguments whose fixed[k] flag is set held
 * at value[k]: out takes the remaining arguments in order. Linear functions
 * fold into the intercept; other function types take one argument, so either
 * nothing or everything is fixed. */
static int fold_function(const tlbf_function *f, int n_args, const int *fixed, const double *value,
                         tlbf_function *out, int *free_pos, int *n_free, const char *what,
                         tlbf_error *err)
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
    if (nfixed == 0) return tlbf_function_copy(out, f, err);
    if (nf == 0) return tlbf_function_make_constant(out, tlbf_function_value(f, x), err);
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
    if (!sys) return;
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
    tlbf_notes_free(&sys->notes);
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
            if (tlbf_sys_cross_norm(a[i], a[k]) < 1e-3) {
                ok = 0;
                break;
            }
    if (ok) {
        /* also require the triple not to be coplanar */
        double c0 = a[0][1] * a[1][2] - a[0][2] * a[1][1],
               c1 = a[0][2] * a[1][0] - a[0][0] * a[1][2],
               c2 = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        if (fabs(c0 * a[2][0] + c1 * a[2][1] + c2 * a[2][2]) > 1e-3) return 0;
    }
    double basis[3][3];
    int nb = 0;
    for (int i = 0; i < 3; ++i) {
        if (unused[first + i]) continue;
        double v[3];
        memcpy(v, a[i], sizeof v);
        for (int b = 0; b < nb; ++b) {
            double d = v[0] * basis[b][0] + v[1] * basis[b][1] + v[2] * basis[b][2];
            for (int c = 0; c < 3; ++c)
                v[c] -= d * basis[b][c];
        }
        if (tlbf_sys_normalize3(v, basis[nb]))
            return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                                  "joint '%s': its %s axes that move are linearly dependent "
                                  "(Simbody's function-based mobilizer needs independent axes)",
                                  jname, first == 0 ? "rotation" : "translation");
        ++nb;
    }
    static const double e[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int i = 0; i < 3; ++i) {
        if (!unused[first + i]) continue;
        for (int c = 0; c < 3; ++c) {
            double v[3] = {e[c][0], e[c][1], e[c][2]};
            for (int b = 0; b < nb; ++b) {
                double d = v[0] * basis[b][0] + v[1] * basis[b][1] + v[2] * basis[b][2];
                for (int k = 0; k < 3; ++k)
                    v[k] -= d * basis[b][k];
            }
            if (!tlbf_sys_normalize3(v, basis[nb]) &&
                sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) > 0.1) {
                memcpy(a[i], basis[nb], sizeof basis[nb]);
                ++nb;
                break;
            }
        }
    }
    return 0;
}

/* The axes of a custom joint: each axis's function with the locked
 * coordinates folded in as constants; unused[a] marks axes that move nothing,
 * used_mob[m] the mobilities some axis depends on. */
static int compile_custom_axes(tlbf_system *sys, const tlbf_joint_desc *j, const double *qdef,
                               tlbf_sb_axis *ax, int n_mob, const int *mob_desc,
                               tlbf_function fn[6], int unused[6], int used_mob[6], tlbf_error *err)
{
    const tlbf_model_desc *d = &sys->desc;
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
                continue;
            }
            int m = -1;
            for (int q = 0; q < n_mob; ++q)
                if (mob_desc[q] == c) m = q;
            if (m < 0)
                return tlbf_error_set(
                    err, TLBF_EUNSUPPORTED,
                    "%s:%d: joint '%s': its %s axis %d is driven by coordinate '%s' of "
                    "joint '%s'; an axis driven by another joint's coordinate is not "
                    "supported (express it as a coordinate of this joint plus a coupling)",
                    tlbf_sys_source_name(d), j->loc.line, j->name,
                    a < 3 ? "rotation" : "translation", a < 3 ? a + 1 : a - 2, d->coords[c].name,
                    d->joints[d->coords[c].joint].name);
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
        int rc = fold_function(&da->function, da->n_coords, fixed, val, &fn[a], free_pos, &nf, what,
                               err);
        if (rc) return rc;
        ax[a].function = &fn[a];
        ax[a].n_args = nf;
        for (int k = 0; k < nf; ++k) {
            int c = da->coords[free_pos[k]];
            for (int q = 0; q < n_mob; ++q)
                if (mob_desc[q] == c) {
                    ax[a].args[k] = q;
                    used_mob[q] = 1;
                }
        }
        if (nf == 0 && tlbf_function_value(&fn[a], NULL) == 0.0) unused[a] = 1;
    }
    return 0;
}

/* The axes of a PIN (z), UNIVERSAL (x, y) or GIMBAL (x, y, z) joint with some
 * coordinates locked: identity functions of the free ones, constants for the
 * locked ones. Simbody composes R(f0,a0) R(f1,a1) R(f2,a2): with slots x, y, z
 * in that order this is the body-fixed sequence of the original joint. */
static int compile_partly_locked_axes(tlbf_system *sys, const tlbf_joint_desc *j,
                                      const double *qdef, tlbf_sb_axis *ax, int n_mob,
                                      const int *mob_desc, tlbf_function fn[6], int unused[6],
                                      int used_mob[6], tlbf_error *err)
{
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
            for (int q = 0; q < n_mob; ++q)
                if (mob_desc[q] == c) {
                    ax[a].args[0] = q;
                    used_mob[q] = 1;
                }
            unused[a] = 0;
        }
        if (rc) return rc;
        ax[a].function = &fn[a];
    }
    return 0;
}

/* Every mobility must drive an axis; axis directions become unit vectors and
 * each triple independent (repair_axes). */
static int finish_function_axes(const tlbf_system *sys, const tlbf_joint_desc *j, tlbf_sb_axis *ax,
                                const int unused[6], const int used_mob[6], int n_mob,
                                const int *mob_desc, tlbf_error *err)
{
    const tlbf_model_desc *d = &sys->desc;
    for (int q = 0; q < n_mob; ++q)
        if (!used_mob[q])
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "%s:%d: joint '%s': coordinate '%s' drives none of its axes "
                                  "(it would be a mobility without motion)",
                                  tlbf_sys_source_name(d), j->loc.line, j->name,
                                  d->coords[mob_desc[q]].name);
    for (int a = 0; a < 6; ++a) {
        double k[3];
        if (tlbf_sys_normalize3(ax[a].axis, k)) {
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
    if (!rc) rc = repair_axes(ax, unused, 3, j->name, err);
    return rc;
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
    tlbf_sys_frame_to_transform(&j->in_parent, &out->X_PF);
    tlbf_sys_frame_to_transform(&j->in_child, &out->X_BM);
    *n_mob = 0;
    int n_locked = 0;
    for (int k = 0; k < j->n_coords; ++k)
        n_locked += sys->coord_kind[j->coords[k]] == COORD_LOCKED;
    int all_locked = n_locked == j->n_coords;

    if (j->type == TLBF_JOINT_WELD || (all_locked && j->type != TLBF_JOINT_CUSTOM)) {
        out->type = TLBF_SB_WELD;
        if (j->type != TLBF_JOINT_WELD) {
            tlbf_sb_transform X_FM;
            tlbf_sys_joint_X_FM(j, qdef, &X_FM);
            tlbf_sys_transform_mul(&out->X_PF, &X_FM, &out->X_PF);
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
                              tlbf_sys_source_name(d), j->loc.line, j->name,
                              j->type == TLBF_JOINT_BALL ? "ball" : "free");

    /* Function-based joint: CUSTOM, or PIN/UNIVERSAL/GIMBAL with some locked
     * coordinates (their x/y/z rotations are the same body-fixed sequence). */
    int unused[6] = {0}, used_mob[6] = {0};
    for (int k = 0; k < j->n_coords; ++k)
        if (sys->coord_kind[j->coords[k]] == COORD_SYSTEM ||
            sys->coord_kind[j->coords[k]] == COORD_KINEMATIC)
            mob_desc[(*n_mob)++] = j->coords[k];
    int rc = j->type == TLBF_JOINT_CUSTOM
        ? compile_custom_axes(sys, j, qdef, out->axes, *n_mob, mob_desc, fn, unused, used_mob, err)
        : compile_partly_locked_axes(sys, j, qdef, out->axes, *n_mob, mob_desc, fn, unused,
                                     used_mob, err);
    if (!rc) rc = finish_function_axes(sys, j, out->axes, unused, used_mob, *n_mob, mob_desc, err);
    if (rc) return rc;

    if (*n_mob == 0) {
        /* every coordinate locked: a weld at the composed transform */
        tlbf_sb_transform X_FM;
        tlbf_sys_joint_X_FM(j, qdef, &X_FM);
        out->type = TLBF_SB_WELD;
        tlbf_sys_transform_mul(&out->X_PF, &X_FM, &out->X_PF);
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
        if (!c->active || sys->coord_kind[c->dependent] == COORD_LOCKED || mark[c0]) continue;
        int top = 0;
        stack[top] = c0;
        pos[top] = 0;
        mark[c0] = 1;
        while (top >= 0 && !rc) {
            int ci = stack[top];
            const tlbf_coupling_desc *cc = &d->couplings[ci];
            if (pos[top] < cc->n_independent) {
                int dep = sys->coupling_of[cc->independent[pos[top]++]];
                if (dep < 0 || mark[dep] == 2) continue;
                if (mark[dep] == 1) {
                    rc = tlbf_error_set(err, TLBF_EINVAL,
                                        "%s:%d: coupling '%s' is part of a cycle of couplings "
                                        "(a coordinate depends on itself)",
                                        tlbf_sys_source_name(d), cc->loc.line, cc->name);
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
        if (d->bodies[b].mass >= TLBF_SYS_MASSLESS_KG) cand[b] = 0;
        for (int c = 0; c < j->n_coords; ++c) {
            int q = j->coords[c];
            if (sys->coord_kind[q] == COORD_LOCKED) continue;
            moves[b] = 1;
            if (sys->coupling_of[q] < 0) cand[b] = 0;
        }
        if (!cand[b] && j->parent > 0) cand[j->parent] = 0;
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
        } else if (moves[b] && d->bodies[b].mass < TLBF_SYS_MASSLESS_KG && !rc) {
            rc = tlbf_error_set(err, TLBF_ENUMERIC,
                                "%s:%d: body '%s' has no mass but moves (joint '%s'): Simbody's "
                                "dynamics would be singular; give it a mass (e.g. 1e-4 kg as MoBL "
                                "does) or weld it (lock its coordinates)",
                                tlbf_sys_source_name(d), d->bodies[b].loc.line, d->bodies[b].name,
                                j->name);
        }
    }
    free(cand);
    free(moves);
    return rc;
}

/* Largest gravity accepted (m/s^2, about 100 g): anything above is a unit
 * or typing error, and left in it makes the dynamics overflow into messages
 * about singular mass matrices that hide the cause. */
#define TLBF_SYS_MAX_GRAVITY 1e3

/* Gravity must be finite and of physical magnitude. */
static int check_gravity(const tlbf_model_desc *d, tlbf_error *err)
{
    const double *g = d->gravity;
    if (!tlbf_all_finite(g, 3))
        return tlbf_error_set(err, TLBF_ENUMERIC, "%s: gravity (%g, %g, %g) is not finite",
                              tlbf_sys_source_name(d), g[0], g[1], g[2]);
    double mag = hypot(hypot(g[0], g[1]), g[2]); /* no overflow at 1e308 */
    if (!(mag <= TLBF_SYS_MAX_GRAVITY))
        return tlbf_error_set(
            err, TLBF_ENUMERIC,
            "%s: gravity (%g, %g, %g) m/s^2 has magnitude %g, above the %g m/s^2 "
            "(about 100 g) tlbf accepts; gravity is in m/s^2, e.g. (0, -9.80665, 0)",
            tlbf_sys_source_name(d), g[0], g[1], g[2], mag, TLBF_SYS_MAX_GRAVITY);
    return 0;
}

/* An axis driven by another joint's coordinate (OpenSim allows it) is not
 * supported: say so before validation calls it a bad index. */
static int check_foreign_axes(const tlbf_model_desc *d, tlbf_error *err)
{
    for (int ji = 0; ji < d->n_joints; ++ji) {
        const tlbf_joint_desc *j = &d->joints[ji];
        if (j->type != TLBF_JOINT_CUSTOM) continue;
        for (int a = 0; a < 6; ++a)
            for (int k = 0; k < j->axes[a].n_coords && k < 6; ++k) {
                int c = j->axes[a].coords[k], mine = 0;
                for (int m = 0; m < j->n_coords && m < 6; ++m)
                    mine |= j->coords[m] == c;
                if (!mine && c >= 0 && c < d->n_coords && d->coords[c].joint != ji &&
                    d->coords[c].joint >= 0 && d->coords[c].joint < d->n_joints)
                    return tlbf_error_set(
                        err, TLBF_EUNSUPPORTED,
                        "%s:%d: joint '%s': its %s axis %d is driven by coordinate '%s' of joint "
                        "'%s'; an axis driven by another joint's coordinate is not supported "
                        "(give the joint its own coordinate and couple it)",
                        tlbf_sys_source_name(d), j->loc.line, j->name,
                        a < 3 ? "rotation" : "translation", a < 3 ? a + 1 : a - 2,
                        d->coords[c].name, d->joints[d->coords[c].joint].name);
            }
    }
    return 0;
}

/* A note that could not be recorded is an error, never dropped silently. */
static int note_rc(int rc, tlbf_error *err)
{
    return rc ? tlbf_error_set(err, rc, "out of memory recording a compiler note") : 0;
}

/* Step 1: coordinates locked or not, and which coupling (if any) sets each.
 * Locked dependents keep their default values; locked independents are
 * constants: a locked coordinate is held exactly at default_value (OpenSim's
 * rule), not at a value computed through the couplings. */
static int classify_coordinates(tlbf_system *sys, double *qdef, tlbf_error *err)
{
    const tlbf_model_desc *d = &sys->desc;
    for (int i = 0; i < d->n_coords; ++i) {
        sys->coord_kind[i] = d->coords[i].locked ? COORD_LOCKED : COORD_SYSTEM;
        sys->coupling_of[i] = -1;
        qdef[i] = d->coords[i].default_value;
    }
    for (int c = 0; c < d->n_couplings; ++c) {
        const tlbf_coupling_desc *cp = &d->couplings[c];
        if (!cp->active) continue;
        if (sys->coord_kind[cp->dependent] == COORD_LOCKED) {
            int rc = tlbf_notes_add(&sys->notes,
                                    "%s:%d: coupling '%s' dropped: its dependent coordinate '%s' "
                                    "is locked",
                                    tlbf_sys_source_name(d), cp->loc.line, cp->name,
                                    d->coords[cp->dependent].name);
            if (rc) return note_rc(rc, err);
            continue;
        }
        if (sys->coupling_of[cp->dependent] >= 0)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "%s:%d: coordinate '%s' is the dependent of two couplings ('%s' "
                                  "and '%s')",
                                  tlbf_sys_source_name(d), cp->loc.line,
                                  d->coords[cp->dependent].name,
                                  d->couplings[sys->coupling_of[cp->dependent]].name, cp->name);
        sys->coupling_of[cp->dependent] = c;
    }
    return 0;
}

/* Step 2: the joints in topological order from ground (order[0..*n_order)). */
static int order_joints(tlbf_system *sys, int *order, int *added, int *n_order, tlbf_error *err)
{
    const tlbf_model_desc *d = &sys->desc;
    for (int b0 = 0; b0 < d->n_bodies; ++b0)
        sys->body_joint[b0] = -1;
    for (int ji = 0; ji < d->n_joints; ++ji)
        sys->body_joint[d->joints[ji].child] = ji;
    *n_order = 0;
    added[0] = 1;
    for (int progress = 1; progress;) {
        progress = 0;
        for (int ji = 0; ji < d->n_joints; ++ji) {
            const tlbf_joint_desc *j = &d->joints[ji];
            if (!added[j->child] && added[j->parent]) {
                added[j->child] = 1;
                order[(*n_order)++] = ji;
                progress = 1;
            }
        }
    }
    if (*n_order != d->n_bodies - 1)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: %d of %d bodies are not connected to ground by joints",
                              tlbf_sys_source_name(d), d->n_bodies - 1 - *n_order, d->n_bodies - 1);
    return 0;
}

/* A note listing the kinematic-only bodies, and their coordinates' default
 * values through the couplings. */
static int note_kinematic_bodies(tlbf_system *sys, double *qdef, tlbf_error *err)
{
    const tlbf_model_desc *d = &sys->desc;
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
        if (shown < sys->n_kinematic) snprintf(list + len, sizeof list - len, ", ...");
        int rc = tlbf_notes_add(&sys->notes,
                                "%s: %d massless bodies whose motion is fully prescribed by "
                                "couplings are kinematic-only (left out of the dynamics, poses "
                                "still available): %s",
                                tlbf_sys_source_name(d), sys->n_kinematic, list);
        if (rc) return note_rc(rc, err);
    }
    for (int k = 0; k < sys->n_assemble; ++k) {
        const tlbf_coupling_desc *cp = &d->couplings[sys->assemble_order[k]];
        double x[6];
        for (int a = 0; a < cp->n_independent; ++a)
            x[a] = qdef[cp->independent[a]];
        if (sys->coord_kind[cp->dependent] == COORD_KINEMATIC)
            qdef[cp->dependent] = tlbf_function_value(&cp->function, x);
    }
    return 0;
}

/* Step 3: one bridge body per kept description body, in topological order;
 * desc_to_sbq[] receives the bridge q index of every mobility. */
static int add_bodies(tlbf_system *sys, tlbf_sb_builder *b, const int *order, int n_order,
                      const double *qdef, int *desc_to_sbq, tlbf_error *err)
{
    const tlbf_model_desc *d = &sys->desc;
    int rc = 0;
    for (int k = 0; k < n_order && !rc; ++k) {
        int ji = order[k];
        const tlbf_joint_desc *j = &d->joints[ji];
        int child = j->child;
        if (sys->body_to_sb[child] < 0) continue;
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
                tlbf_error_prefix(err, "%s:%d: body '%s' (joint '%s'): ", tlbf_sys_source_name(d),
                                  bd->loc.line, bd->name, j->name);
            sys->body_to_sb[child] = bi;
            for (int m = 0; m < n_mob; ++m)
                desc_to_sbq[mob_desc[m]] = first_q + m;
        }
        for (int a = 0; a < 6; ++a)
            tlbf_function_free(&fn[a]);
    }
    return rc;
}

/* The system order: unlocked, not kinematic-only, in description order. */
static int map_system_coordinates(tlbf_system *sys, const int *desc_to_sbq, tlbf_error *err)
{
    const tlbf_model_desc *d = &sys->desc;
    sys->n = 0;
    for (int i = 0; i < d->n_coords; ++i) {
        if (sys->coord_kind[i] != COORD_SYSTEM) continue;
        if (desc_to_sbq[i] < 0)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "%s:%d: coordinate '%s' is not a mobility of its joint '%s'",
                                  tlbf_sys_source_name(d), d->coords[i].loc.line, d->coords[i].name,
                                  d->joints[d->coords[i].joint].name);
        sys->desc_to_sys[i] = sys->n;
        sys->sys_to_desc[sys->n] = i;
        sys->sys_to_sb[sys->n] = desc_to_sbq[i];
        ++sys->n;
    }
    return 0;
}

/* Step 4: one coupling constraint per active coupling whose dependent is a
 * system coordinate, locked independents folded in as constants. */
static int add_coupling(tlbf_system *sys, tlbf_sb_builder *b, int c, const double *qdef,
                        const int *desc_to_sbq, tlbf_error *err)
{
    const tlbf_model_desc *d = &sys->desc;
    const tlbf_coupling_desc *cp = &d->couplings[c];
    int fixed[6] = {0}, free_pos[6], nf = 0, ind[6];
    double val[6] = {0};
    for (int a = 0; a < cp->n_independent; ++a) {
        int q = cp->independent[a];
        if (sys->coord_kind[q] == COORD_LOCKED) {
            fixed[a] = 1;
            val[a] = qdef[q];
        } else if (sys->coord_kind[q] == COORD_KINEMATIC) {
            return tlbf_error_set(err, TLBF_EUNSUPPORTED,
                                  "%s:%d: coupling '%s': its independent coordinate '%s' belongs "
                                  "to a kinematic-only (massless) body",
                                  tlbf_sys_source_name(d), cp->loc.line, cp->name,
                                  d->coords[q].name);
        }
    }
    tlbf_function f;
    char what[256];
    snprintf(what, sizeof what, "coupling '%s'", cp->name);
    int rc =
        fold_function(&cp->function, cp->n_independent, fixed, val, &f, free_pos, &nf, what, err);
    if (rc) return rc;
    for (int a = 0; a < nf; ++a)
        ind[a] = desc_to_sbq[cp->independent[free_pos[a]]];
    rc = tlbf_sb_add_coupling(b, desc_to_sbq[cp->dependent], nf, ind, &f, err);
    if (rc)
        tlbf_error_prefix(err, "%s:%d: coupling '%s': ", tlbf_sys_source_name(d), cp->loc.line,
                          cp->name);
    for (int a = 0; a < cp->n_independent && !rc; ++a)
        if (fixed[a])
            rc = note_rc(tlbf_notes_add(&sys->notes,
                                        "%s:%d: coupling '%s': locked independent coordinate '%s' "
                                        "held at %g",
                                        tlbf_sys_source_name(d), cp->loc.line, cp->name,
                                        d->coords[cp->independent[a]].name, val[a]),
                         err);
    tlbf_function_free(&f);
    sys->row_coupling[sys->nc++] = c;
    return rc;
}

/* Step 5: build, and check the sizes Simbody reports. The builder is
 * consumed whatever happens. */
static int finish_build(tlbf_system *sys, tlbf_sb_builder *b, tlbf_error *err)
{
    const tlbf_model_desc *d = &sys->desc;
    int rc = tlbf_sb_build(b, &sys->sb, err);
    if (rc) return tlbf_error_prefix(err, "%s: ", tlbf_sys_source_name(d));
    if (tlbf_sb_nq(sys->sb) != sys->n || tlbf_sb_nu(sys->sb) != sys->n ||
        tlbf_sb_nconstraints(sys->sb) != sys->nc)
        return tlbf_error_set(err, TLBF_ESIMBODY,
                              "%s: compiled system has nq %d, nu %d, %d constraint rows; "
                              "expected %d, %d, %d",
                              tlbf_sys_source_name(d), tlbf_sb_nq(sys->sb), tlbf_sb_nu(sys->sb),
                              tlbf_sb_nconstraints(sys->sb), sys->n, sys->n, sys->nc);
    return 0;
}

/* Steps 1-5 on a system holding its copy of the description. */
static int compile_system(tlbf_system *sys, tlbf_error *err)
{
    const tlbf_model_desc *d = &sys->desc;
    tlbf_sb_builder *b = NULL;
    int n_order = 0;
    int *order = malloc(((size_t)d->n_joints + 1) * sizeof *order);
    int *added = calloc((size_t)d->n_bodies + 1, sizeof *added);
    int *desc_to_sbq = malloc(((size_t)d->n_coords + 1) * sizeof *desc_to_sbq);
    double *qdef = malloc(((size_t)d->n_coords + 1) * sizeof *qdef);
    int rc = 0;
    if (!order || !added || !desc_to_sbq || !qdef || alloc_arrays(sys))
        rc = tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    if (!rc) rc = classify_coordinates(sys, qdef, err);
    if (!rc) rc = order_joints(sys, order, added, &n_order, err);
    if (!rc) rc = classify_bodies(sys, order, n_order, err);
    if (!rc) rc = order_couplings(sys, err);
    if (!rc) rc = note_kinematic_bodies(sys, qdef, err);
    if (!rc) rc = tlbf_sb_builder_create(d->gravity, &b, err);
    if (!rc) {
        sys->body_to_sb[0] = 0;
        for (int i = 0; i < d->n_coords; ++i)
            sys->desc_to_sys[i] = desc_to_sbq[i] = -1;
        rc = add_bodies(sys, b, order, n_order, qdef, desc_to_sbq, err);
    }
    if (!rc) rc = map_system_coordinates(sys, desc_to_sbq, err);
    sys->nc = 0;
    for (int c = 0; c < d->n_couplings && !rc; ++c)
        if (d->couplings[c].active && sys->coord_kind[d->couplings[c].dependent] == COORD_SYSTEM)
            rc = add_coupling(sys, b, c, qdef, desc_to_sbq, err);
    if (!rc) {
        rc = finish_build(sys, b, err);
        b = NULL;
    }
    tlbf_sb_builder_free(b);
    free(order);
    free(added);
    free(desc_to_sbq);
    free(qdef);
    return rc;
}

int tlbf_system_build(const tlbf_model_desc *d_in, tlbf_system **out, tlbf_error *err)
{
    if (!d_in || !out) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_system_build: NULL argument");
    *out = NULL;
    int rc = check_foreign_axes(d_in, err);
    /* massless moving bodies are allowed here: the compiler applies its own
     * policy (kinematic-only bodies, else an error naming the body) */
    if (!rc) rc = tlbf_model_desc_validate_ex(d_in, TLBF_VALIDATE_KINEMATIC, err);
    if (!rc) rc = check_gravity(d_in, err);
    if (rc) return rc;
    tlbf_system *sys = calloc(1, sizeof *sys);
    if (!sys) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    sys->conservative = 1;
    rc = tlbf_model_desc_copy(&sys->desc, d_in, err);
    if (rc) {
        free(sys);
        return rc;
    }
    rc = compile_system(sys, err);
    if (rc) {
        tlbf_system_free(sys);
        return rc;
    }
    *out = sys;
    return 0;
}
