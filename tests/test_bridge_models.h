/* bridge_models.h - models shared by the bridge tests (tests/test_bridge*.c),
 * built through the bridge's C builder only. Header-only (static functions)
 * because the test CMake glob links only tests/tlbf_test_util.c. */
#ifndef TLBF_BRIDGE_MODELS_H
#define TLBF_BRIDGE_MODELS_H

#include "tlbf_simbody.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static inline tlbf_sb_transform bm_identity(void)
{
    tlbf_sb_transform X;
    memset(&X, 0, sizeof X);
    X.R[0] = X.R[4] = X.R[8] = 1.0;
    return X;
}

/* Transform with rotation from body-fixed x-y-z angles and an offset. */
static inline tlbf_sb_transform bm_xform(double ax, double ay, double az, double px, double py,
                                         double pz)
{
    tlbf_sb_transform X;
    const double a[3] = {ax, ay, az};
    tlbf_rotation_from_xyz(a, X.R);
    X.p[0] = px;
    X.p[1] = py;
    X.p[2] = pz;
    return X;
}

static inline tlbf_sb_joint bm_joint(tlbf_sb_joint_type type, tlbf_sb_transform X_PF,
                                     tlbf_sb_transform X_BM)
{
    tlbf_sb_joint j;
    memset(&j, 0, sizeof j);
    j.type = type;
    j.X_PF = X_PF;
    j.X_BM = X_BM;
    return j;
}

/* Axis a of a function joint: unit direction e_dir (0 x, 1 y, 2 z), driven by
 * f (NULL: a free axis the builder completes) of the joint's mobilities
 * arg0 (and arg1 when n_args is 2). */
static inline void bm_axis(tlbf_sb_joint *j, int a, int dir, tlbf_function *f, int n_args, int arg0,
                           int arg1)
{
    j->axes[a].axis[dir] = 1;
    j->axes[a].function = f;
    j->axes[a].n_args = n_args;
    j->axes[a].args[0] = arg0;
    j->axes[a].args[1] = arg1;
}

/* Functions used by the chain: kept alive by the caller (the builder copies
 * them, so these may be freed right after build). */
typedef struct bm_functions {
    tlbf_function lin[8];
    int nlin;
    tlbf_function spline[4];
    double sx[4][6], sy[4][6];
    int nspline;
} bm_functions;

static inline tlbf_function *bm_linear(bm_functions *F, int n_args, const double *slopes,
                                       double intercept)
{
    tlbf_function *f = &F->lin[F->nlin++];
    if (tlbf_function_make_linear(f, n_args, slopes, intercept, NULL) != TLBF_OK) return NULL;
    return f;
}

/* A natural cubic spline through 6 knots on [-2, 2] of a smooth curve
 * a sin(k x) + c x (the builder prepares its own copy). */
static inline tlbf_function *bm_spline(bm_functions *F, tlbf_function_type type, double a, double k,
                                       double c)
{
    const int i = F->nspline++;
    tlbf_function *f = &F->spline[i];
    memset(f, 0, sizeof *f);
    for (int j = 0; j < 6; ++j) {
        F->sx[i][j] = -2.0 + 0.8 * j;
        F->sy[i][j] = a * sin(k * F->sx[i][j]) + c * F->sx[i][j];
    }
    f->type = type;
    f->n_args = 1;
    f->n = 6;
    f->x = F->sx[i];
    f->y = F->sy[i];
    f->scale = 1.0;
    return f;
}

static inline void bm_functions_free(bm_functions *F)
{
    for (int i = 0; i < F->nlin; ++i)
        tlbf_function_free(&F->lin[i]);
    F->nlin = 0;
    /* splines point at arrays inside F: nothing to free */
}

/* The 13-coordinate spatial chain of the bridge tests and benchmark:
 *   body 1 gimbal      q0 q1 q2
 *   body 2 universal   q3 q4
 *   body 3 pin         q5
 *   body 4 function    q6 q7 q8  (x rotation = q6, y rotation = spline(q7),
 *                                  z rotation = 0.5 q6 + q8, x translation = 0.05 q8)
 *   body 5 pin         q9
 *   body 6 gimbal      q10 q11 q12
 * with `ncoupling` (0..5) couplings, in this order:
 *   q3  = 0.5 q0 - 0.2 q1 + 0.1      (linear)
 *   q5  = natural spline(q2)
 *   q9  = 0.3 q6 - 0.25 q7           (linear)
 *   q11 = SimmSpline(q10)
 *   q12 = -0.4 q8 + 0.05             (linear)
 * Gravity (0, -9.80665, 0). Returns 0 or a TLBF_E* code. */
static inline int bm_build_chain13_ex(int ncoupling, int simbody_function_based,
                                      tlbf_sb_model **model, tlbf_error *err)
{
    const double grav[3] = {0, -9.80665, 0};
    tlbf_sb_builder *b = NULL;
    bm_functions F;
    memset(&F, 0, sizeof F);
    int rc = tlbf_sb_builder_create(grav, &b, err);
    if (rc) return rc;
    tlbf_sb_builder_use_simbody_function_based(b, simbody_function_based);
    int body, q0;
    const double I1[6] = {0.02, 0.015, 0.01, 0.001, -0.0005, 0.0008};
    const double I2[6] = {0.01, 0.012, 0.006, 0.0, 0.0002, 0.0};
    const double c1[3] = {0.02, -0.15, 0.01}, c2[3] = {-0.01, -0.12, 0.02};
    tlbf_sb_joint j;

    j = bm_joint(TLBF_SB_GIMBAL, bm_xform(0.1, 0.2, -0.1, 0, 0, 0), bm_xform(0, 0, 0, 0, 0.05, 0));
    if ((rc = tlbf_sb_add_body(b, "b1_gimbal", 1.5, c1, I1, 0, &j, &body, &q0, err))) goto fail;
    j = bm_joint(TLBF_SB_UNIVERSAL, bm_xform(0, 0.3, 0, 0.01, -0.3, 0.0),
                 bm_xform(0.2, 0, 0, 0, 0.02, 0));
    if ((rc = tlbf_sb_add_body(b, "b2_universal", 1.2, c2, I2, 1, &j, &body, &q0, err))) goto fail;
    j = bm_joint(TLBF_SB_PIN, bm_xform(0.4, 0, 0.2, 0.0, -0.25, 0.02), bm_identity());
    if ((rc = tlbf_sb_add_body(b, "b3_pin", 0.9, c1, I1, 2, &j, &body, &q0, err))) goto fail;

    j = bm_joint(TLBF_SB_FUNCTION, bm_xform(0, 0, 0.3, 0.0, -0.3, 0.0), bm_identity());
    j.n_mobilities = 3;
    {
        const double s_x[1] = {1.0};
        const double s_z[2] = {0.5, 1.0};
        const double s_t[1] = {0.05};
        bm_axis(&j, 0, 0, bm_linear(&F, 1, s_x, 0.0), 1, 0, 0);
        bm_axis(&j, 1, 1, bm_spline(&F, TLBF_FN_NATURAL_CUBIC_SPLINE, 0.8, 0.9, 0.3), 1, 1, 0);
        bm_axis(&j, 2, 2, bm_linear(&F, 2, s_z, 0.0), 2, 0, 2);
        bm_axis(&j, 3, 0, bm_linear(&F, 1, s_t, 0.0), 1, 2, 0);
        bm_axis(&j, 4, 1, NULL, 0, 0, 0);
        bm_axis(&j, 5, 2, NULL, 0, 0, 0);
    }
    if ((rc = tlbf_sb_add_body(b, "b4_function", 1.1, c2, I2, 3, &j, &body, &q0, err))) goto fail;
    j = bm_joint(TLBF_SB_PIN, bm_xform(-0.2, 0.1, 0, 0.0, -0.28, 0.0), bm_identity());
    if ((rc = tlbf_sb_add_body(b, "b5_pin", 0.8, c1, I1, 4, &j, &body, &q0, err))) goto fail;
    j = bm_joint(TLBF_SB_GIMBAL, bm_xform(0, 0, 0, 0.02, -0.3, 0.0),
                 bm_xform(0.1, -0.1, 0, 0, 0, 0));
    if ((rc = tlbf_sb_add_body(b, "b6_gimbal", 0.6, c2, I2, 5, &j, &body, &q0, err))) goto fail;

    {
        const double l1[2] = {0.5, -0.2}, l3[2] = {0.3, -0.25}, l5[1] = {-0.4};
        const int i1[2] = {0, 1}, i2[1] = {2}, i3[2] = {6, 7}, i4[1] = {10}, i5[1] = {8};
        if (ncoupling > 0 &&
            (rc = tlbf_sb_add_coupling(b, 3, 2, i1, bm_linear(&F, 2, l1, 0.1), err)))
            goto fail;
        if (ncoupling > 1 &&
            (rc = tlbf_sb_add_coupling(
                 b, 5, 1, i2, bm_spline(&F, TLBF_FN_NATURAL_CUBIC_SPLINE, 0.6, 1.1, 0.2), err)))
            goto fail;
        if (ncoupling > 2 &&
            (rc = tlbf_sb_add_coupling(b, 9, 2, i3, bm_linear(&F, 2, l3, 0.0), err)))
            goto fail;
        if (ncoupling > 3 &&
            (rc = tlbf_sb_add_coupling(b, 11, 1, i4,
                                       bm_spline(&F, TLBF_FN_SIMM_SPLINE, 0.5, 0.7, -0.1), err)))
            goto fail;
        if (ncoupling > 4 &&
            (rc = tlbf_sb_add_coupling(b, 12, 1, i5, bm_linear(&F, 1, l5, 0.05), err)))
            goto fail;
    }
    rc = tlbf_sb_build(b, model, err);
    bm_functions_free(&F);
    return rc;
fail:
    tlbf_sb_builder_free(b);
    bm_functions_free(&F);
    return rc;
}

static inline int bm_build_chain13(int ncoupling, tlbf_sb_model **model, tlbf_error *err)
{
    return bm_build_chain13_ex(ncoupling, 0, model, err);
}

/* max |v[i]|, NaN if any entry is NaN (so a NaN never passes a bound). */
static inline double bm_max_abs(const double *v, int n)
{
    double m = 0;
    for (int i = 0; i < n; ++i)
        if (fabs(v[i]) > m || isnan(v[i])) m = fabs(v[i]);
    return m;
}

/* max |a[i] - b[i]|, NaN if any difference is NaN. */
static inline double bm_max_abs_diff(const double *a, const double *b, int n)
{
    double m = 0;
    for (int i = 0; i < n; ++i) {
        const double d = fabs(a[i] - b[i]);
        if (d > m || isnan(d)) m = d;
    }
    return m;
}

/* Uniform random number in [lo, hi) from a caller-held LCG seed (the tests
 * must be reproducible; rand() is shared global state). */
static inline double bm_rand(unsigned long long *seed, double lo, double hi)
{
    *seed = *seed * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * (double)(*seed >> 11) / 9007199254740992.0;
}

/* A random consistent state: random q, u in [-1, 1], then the couplings
 * are satisfied by moving the dependent coordinates. */
static inline int bm_random_state(const tlbf_sb_model *m, tlbf_sb_state *s,
                                  unsigned long long *seed, tlbf_error *err)
{
    double q[64], u[64];
    const int n = tlbf_sb_nq(m);
    for (int i = 0; i < n; ++i) {
        q[i] = bm_rand(seed, -1.0, 1.0);
        u[i] = bm_rand(seed, -1.0, 1.0);
    }
    int rc = tlbf_sb_set_q(m, s, q, err);
    if (!rc) rc = tlbf_sb_set_u(m, s, u, err);
    if (!rc) rc = tlbf_sb_project_couplings(m, s, err);
    return rc;
}

/* The start most bridge tests share: bm_build_chain13(ncoupling) and a state
 * of it, at a random consistent configuration drawn from *seed
 * (bm_random_state) unless seed is NULL (then the default state: q = u = 0).
 * On failure nothing is left allocated. */
static inline int bm_chain13_state(int ncoupling, unsigned long long *seed, tlbf_sb_model **m,
                                   tlbf_sb_state **s, tlbf_error *err)
{
    int rc = bm_build_chain13(ncoupling, m, err);
    if (rc) return rc;
    rc = tlbf_sb_state_create(*m, s, err);
    if (!rc && seed) rc = bm_random_state(*m, *s, seed, err);
    if (rc) {
        tlbf_sb_state_free(*s);
        tlbf_sb_model_free(*m);
        *s = NULL;
        *m = NULL;
    }
    return rc;
}

#endif
