/* wrap_ellipsoid.c - one straight path segment against an ellipsoid, as
 * OpenSim's WrapEllipsoid: the path wraps when the segment pierces the
 * ellipsoid, in the plane through its two ends and a surface point c1 that
 * OpenSim's method picks (midpoint, axial = "Frans", hybrid = Frans blended
 * with the "fan" average), moved to the allowed side by a quadrant. In that
 * plane tlbf's tangent points and arc are exact (the plane cuts an ellipse;
 * an affine map takes it to the unit circle, which keeps tangency), where
 * OpenSim iterates to a tolerance and sums chords. The path is shortest
 * only within the plane, so its unit-tension forces are not exact
 * gradients (docs/paths.md, "The analytic engine", measures the gap).
 *
 * Hand-written: no packaged library does OpenSim-style wrapping. */
#include "wrap_internal.h"

#include <math.h>
#include <string.h>

/* OpenSim's WrapEllipsoid constants. */
#define MU_BLEND_MIN 0.7073 /* 100% fan below */
#define MU_BLEND_MAX 0.9    /* 100% Frans above */
#define NUM_FAN_SAMPLES 300
#define SV_BOUNDARY_BLEND 0.3

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

static double normalize3(double v[3])
{
    const double n = sqrt(dot3(v, v));
    if (n > 0.0)
        for (int i = 0; i < 3; ++i)
            v[i] /= n;
    return n;
}

/* The point of the ellipsoid (semi-axes a) closest to x: c_i = a_i^2 x_i /
 * (a_i^2 + lambda) with sum (c_i / a_i)^2 = 1, lambda by safeguarded
 * Newton (the sum falls monotonically in lambda > -min a_i^2) from *start,
 * where the root is left to warm-start the next call. With skip >= 0 the
 * point of the cross-section x_skip = const closest to x (c_skip = x_skip),
 * as OpenSim's findClosestPoint with a special-case axis. Returns 0, or -1
 * when the iteration does not converge. */
static int closest_point_in(const double a[3], const double x[3], double c[3], double *start,
                            int skip)
{
    int k = skip == 0 ? 1 : 0;
    for (int i = 0; i < 3; ++i)
        if (i != skip && a[i] < a[k]) k = i;
    double lo = -a[k] * a[k], hi = sqrt(dot3(x, x)) * fmax(a[0], fmax(a[1], a[2]));
    double lambda = *start > lo && *start < hi ? *start : 0.0;
    for (int it = 0; it < 200; ++it) {
        double f = -1.0, df = 0.0;
        for (int i = 0; i < 3; ++i) {
            if (i == skip) continue;
            const double d = a[i] * a[i] + lambda, q = a[i] * x[i] / d;
            f += q * q;
            df -= 2.0 * q * q / d;
        }
        if (f > 0.0)
            lo = lambda;
        else
            hi = lambda;
        if (fabs(f) < 1e-15 || hi - lo <= 1e-16 * fmax(1.0, fabs(lambda))) break;
        double next = lambda - f / df;
        if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
        lambda = next;
        if (it == 199) return -1;
    }
    *start = lambda;
    for (int i = 0; i < 3; ++i)
        c[i] = i == skip ? x[i] : a[i] * a[i] * x[i] / (a[i] * a[i] + lambda);
    /* x on the smallest axis's symmetry plane, inside: lambda pins at -a_k^2
     * and c_k comes from the surface equation */
    if (lambda <= -a[k] * a[k] * (1.0 - 1e-12)) {
        double rest = 1.0;
        for (int i = 0; i < 3; ++i)
            if (i != k && i != skip) rest -= (c[i] / a[i]) * (c[i] / a[i]);
        c[k] = (x[k] < 0.0 ? -1.0 : 1.0) * a[k] * sqrt(fmax(0.0, rest));
    }
    return 0;
}

/* OpenSim's findClosestPoint treats a point within round-off (2e-13 of
 * the ellipsoid's mean semi-axis) of a symmetry plane in that plane's
 * cross-section (the narrowest, if several): there the 3-d closest point
 * would leave the plane on a side chosen by round-off. */
static int special_axis(const double a[3], const double x[3])
{
    const double tol = 2e-13 * (a[0] + a[1] + a[2]) / 3.0;
    int axis = -1;
    double narrowest = INFINITY;
    for (int i = 0; i < 3; ++i)
        if (fabs(x[i]) <= tol && a[(i + 1) % 3] + a[(i + 2) % 3] < narrowest) {
            narrowest = a[(i + 1) % 3] + a[(i + 2) % 3];
            axis = i;
        }
    return axis;
}

static int closest_point_from(const double a[3], const double x[3], double c[3], double *start)
{
    return closest_point_in(a, x, c, start, special_axis(a, x));
}

/* A 3-vector's Jacobian with respect to the segment's two ends in the
 * surface frame: columns 0-2 the first end a, 3-5 the second b. */
typedef struct jac36 {
    double m[3][6];
} jac36;

static void jac_zero(jac36 *J)
{
    memset(J, 0, sizeof *J);
}

/* out = K J with K 3x3 (row-major); out may be J. */
static void jac_apply(double K[3][3], const jac36 *J, jac36 *out)
{
    jac36 r;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 6; ++j)
            r.m[i][j] = K[i][0] * J->m[0][j] + K[i][1] * J->m[1][j] + K[i][2] * J->m[2][j];
    *out = r;
}

/* dc/dx of the closest point c = a^2 x / (a^2 + lambda): differentiating
 * the surface condition gives dc_i/dx_j = D_i delta_ij - p_i p_j / S with
 * D_i = a_i^2 / (a_i^2 + lambda), p_i = c_i / (a_i^2 + lambda),
 * S = sum_i p_i c_i / a_i^2. Returns -1 where lambda sits at the pole
 * -min a_i^2 (x on the smallest axis's symmetry plane, inside), where c is
 * not differentiable. */
static int closest_point_derivative(const double a[3], const double c[3], double lambda, int skip,
                                    double K[3][3])
{
    double p[3], d[3], S = 0.0;
    for (int i = 0; i < 3; ++i) {
        if (i == skip) { /* c_skip = x_skip */
            d[i] = 1.0;
            p[i] = 0.0;
            continue;
        }
        const double den = a[i] * a[i] + lambda;
        if (!(den > 1e-9 * a[i] * a[i])) return -1;
        d[i] = a[i] * a[i] / den;
        p[i] = c[i] / den;
        S += p[i] * c[i] / (a[i] * a[i]);
    }
    if (!(S > 0.0)) return -1;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            K[i][j] = (i == j ? d[i] : 0.0) - p[i] * p[j] / S;
    return 0;
}

/* The closest point to x and, with J (x's Jacobian on entry), its
 * Jacobian (on return; *grad_ok cleared where it does not exist). */
static int closest_point_jac(const double a[3], const double x[3], double c[3], int skip, jac36 *J,
                             int *grad_ok)
{
    double lambda = 0.0, K[3][3];
    if (skip < 0) skip = special_axis(a, x);
    if (closest_point_in(a, x, c, &lambda, skip)) return -1;
    if (!J) return 0;
    if (closest_point_derivative(a, c, lambda, skip, K))
        *grad_ok = 0;
    else
        jac_apply(K, J, J);
    return 0;
}

/* The chord the segment cuts from the ellipsoid, r1 near a, r2 = r1 + r12,
 * and the Jacobians of r1 and r2 with respect to the ends. */
typedef struct chord {
    double r1[3], r12[3];
    jac36 j1, j2;
} chord;

/* Frans' point: where the chord r1 -> r2 crosses the symmetry plane of the
 * axis most parallel to it; mu and t say how parallel, and where. With J,
 * also the Jacobians of c1 (J), mu and t (dmu, dt). */
static int frans_point(const double a[3], const chord *ch, double *mu, double *t, double c1[3],
                       jac36 *J, double dmu[6], double dt[6], int *grad_ok)
{
    const double *r1 = ch->r1, *r12 = ch->r12;
    double dir[3] = {r12[0], r12[1], r12[2]};
    const double len = normalize3(dir);
    int k = 0;
    for (int i = 1; i < 3; ++i)
        if (fabs(dir[i]) > fabs(dir[k])) k = i;
    *mu = fabs(dir[k]);
    *t = -r1[k] / r12[k];
    double sv[3];
    for (int j = 0; j < 3; ++j)
        sv[j] = r1[j] + *t * r12[j];
    if (J) {
        const double sign = dir[k] < 0.0 ? -1.0 : 1.0;
        for (int c = 0; c < 6; ++c) {
            double d12[3];
            for (int i = 0; i < 3; ++i)
                d12[i] = ch->j2.m[i][c] - ch->j1.m[i][c];
            dt[c] = -(ch->j1.m[k][c] * r12[k] - r1[k] * d12[k]) / (r12[k] * r12[k]);
            dmu[c] = sign * (d12[k] - dir[k] * dot3(dir, d12)) / len;
            for (int i = 0; i < 3; ++i)
                J->m[i][c] = ch->j1.m[i][c] + dt[c] * r12[i] + *t * d12[i];
        }
    }
    /* OpenSim: the closest point of the cross-section sv lies in */
    return closest_point_jac(a, sv, c1, k, J, grad_ok);
}

/* The fan: the mean direction from points along the chord to their closest
 * surface points, from the chord's midpoint; with J its Jacobian. */
static int fan_point(const double a[3], const chord *ch, double c1[3], jac36 *J, int *grad_ok)
{
    const double *r1 = ch->r1, *r12 = ch->r12;
    double sum[3] = {0.0, 0.0, 0.0}, sv[3], c[3], K[3][3];
    double A1[3][3] = {{0.0}}, A2[3][3] = {{0.0}}; /* d sum = A1 dr1 + A2 dr2 */
    double lambda = 0.0; /* warm-started from the previous sample along the chord */
    for (int i = 1; i < NUM_FAN_SAMPLES - 1; ++i) {
        const double tt = (double)i / NUM_FAN_SAMPLES;
        for (int j = 0; j < 3; ++j)
            sv[j] = r1[j] + tt * r12[j];
        if (closest_point_from(a, sv, c, &lambda)) return -1;
        double v[3] = {c[0] - sv[0], c[1] - sv[1], c[2] - sv[2]};
        const double nv = normalize3(v);
        for (int j = 0; j < 3; ++j)
            sum[j] += v[j];
        if (!J) continue;
        if (!(nv > 0.0) || closest_point_derivative(a, c, lambda, special_axis(a, sv), K)) {
            *grad_ok = 0;
            continue;
        }
        /* d(v/|v|) = (I - v v^T) / |v| (K - I) d sv, d sv = (1 - tt) dr1 + tt dr2 */
        for (int r = 0; r < 3; ++r)
            for (int q = 0; q < 3; ++q) {
                double m = 0.0;
                for (int p = 0; p < 3; ++p)
                    m += ((r == p) - v[r] * v[p]) * (K[p][q] - (p == q));
                m /= nv;
                A1[r][q] += (1.0 - tt) * m;
                A2[r][q] += tt * m;
            }
    }
    const double ns = normalize3(sum);
    for (int j = 0; j < 3; ++j)
        c1[j] = r1[j] + 0.5 * r12[j] + sum[j];
    if (!J) return 0;
    for (int col = 0; col < 6; ++col) {
        double ds[3];
        for (int r = 0; r < 3; ++r)
            ds[r] = A1[r][0] * ch->j1.m[0][col] + A1[r][1] * ch->j1.m[1][col] +
                A1[r][2] * ch->j1.m[2][col] + A2[r][0] * ch->j2.m[0][col] +
                A2[r][1] * ch->j2.m[1][col] + A2[r][2] * ch->j2.m[2][col];
        const double along = dot3(sum, ds);
        for (int r = 0; r < 3; ++r)
            J->m[r][col] = 0.5 * (ch->j1.m[r][col] + ch->j2.m[r][col]) +
                (ds[r] - sum[r] * along) / ns;
    }
    return 0;
}

/* The plane point's Jacobian and the derivatives of the numbers the
 * quadrant rule reads (NULL members: values only). */
typedef struct c1_derivs {
    jac36 c1;
    double mu[6], fan_weight[6];
    int ok;
} c1_derivs;

/* OpenSim's hybrid point: Frans where the chord is near an axis, the fan
 * where it is not, a blend between. */
static int hybrid_point(const double a[3], const chord *ch, double c1[3], double *fan_weight,
                        double *mu, c1_derivs *D)
{
    double t, dt[6], dfade[6] = {0.0};
    jac36 *J = D ? &D->c1 : NULL;
    int *ok = D ? &D->ok : NULL;
    if (frans_point(a, ch, mu, &t, c1, J, D ? D->mu : NULL, dt, ok)) return -1;
    if (*mu > MU_BLEND_MIN) { /* fade Frans out where its point nears the chord's ends */
        double fade = 1.0;
        if (t < 0.0 || t > 1.0) {
            fade = 0.0;
        } else if (t < SV_BOUNDARY_BLEND) {
            fade = t / SV_BOUNDARY_BLEND;
            for (int c = 0; D && c < 6; ++c)
                dfade[c] = dt[c] / SV_BOUNDARY_BLEND;
        } else if (t > 1.0 - SV_BOUNDARY_BLEND) {
            fade = (1.0 - t) / SV_BOUNDARY_BLEND;
            for (int c = 0; D && c < 6; ++c)
                dfade[c] = -dt[c] / SV_BOUNDARY_BLEND;
        }
        if (fade < 1.0) {
            for (int c = 0; D && c < 6; ++c)
                D->mu[c] = dfade[c] * (*mu - MU_BLEND_MIN) + fade * D->mu[c];
            *mu = MU_BLEND_MIN + fade * (*mu - MU_BLEND_MIN);
        }
    }
    if (*mu >= MU_BLEND_MAX) return 0;
    double fan[3], fan_c1[3];
    jac36 Jfan;
    if (fan_point(a, ch, fan, D ? &Jfan : NULL, ok) ||
        closest_point_jac(a, fan, fan_c1, -1, D ? &Jfan : NULL, ok))
        return -1;
    if (*mu <= MU_BLEND_MIN) {
        memcpy(c1, fan_c1, sizeof fan_c1);
        *fan_weight = 1.0;
        if (D) {
            D->c1 = Jfan;
            memset(D->fan_weight, 0, sizeof D->fan_weight);
        }
        return 0;
    }
    const double tt = (*mu - MU_BLEND_MIN) / (MU_BLEND_MAX - MU_BLEND_MIN);
    double blend[3];
    for (int j = 0; j < 3; ++j)
        blend[j] = tt * c1[j] + (1.0 - tt) * fan_c1[j];
    *fan_weight = 1.0 - tt;
    if (D)
        for (int c = 0; c < 6; ++c) {
            const double dtt = D->mu[c] / (MU_BLEND_MAX - MU_BLEND_MIN);
            D->fan_weight[c] = -dtt;
            for (int i = 0; i < 3; ++i)
                D->c1.m[i][c] = dtt * (c1[i] - fan_c1[i]) + tt * D->c1.m[i][c] +
                    (1.0 - tt) * Jfan.m[i][c];
        }
    return closest_point_jac(a, blend, c1, -1, J, ok);
}

/* OpenSim's surface point c1 for the wrap plane; fan_weight as OpenSim's
 * (-1 when the fan took no part). With D, the derivatives too. */
static int method_point(const tlbf_wrap_surface *s, const double a[3], const chord *ch,
                        double c1[3], double *fan_weight, double *mu, int *c1_side, c1_derivs *D)
{
    *fan_weight = -1.0;
    *c1_side = 1;
    if (D) memset(D->fan_weight, 0, sizeof D->fan_weight);
    if (s->method == TLBF_WRAP_METHOD_MIDPOINT) {
        double t, dt[6], sv[3];
        int frans_ok = 1; /* only its mu is used */
        if (frans_point(a, ch, mu, &t, c1, D ? &D->c1 : NULL, D ? D->mu : NULL, dt, &frans_ok))
            return -1;
        for (int j = 0; j < 3; ++j)
            sv[j] = ch->r1[j] + 0.5 * ch->r12[j];
        for (int i = 0; D && i < 3; ++i)
            for (int c = 0; c < 6; ++c)
                D->c1.m[i][c] = 0.5 * (ch->j1.m[i][c] + ch->j2.m[i][c]);
        return closest_point_jac(a, sv, c1, -1, D ? &D->c1 : NULL, D ? &D->ok : NULL);
    }
    if (s->method == TLBF_WRAP_METHOD_AXIAL) {
        double t, dt[6];
        if (frans_point(a, ch, mu, &t, c1, D ? &D->c1 : NULL, D ? D->mu : NULL, dt,
                        D ? &D->ok : NULL))
            return -1;
        /* OpenSim starts its tangent points from c1 only when Frans' point
         * lies on the chord; else from the chord's ends, the near side */
        *c1_side = t > 0.0 && t < 1.0;
        return 0;
    }
    return hybrid_point(a, ch, c1, fan_weight, mu, D);
}

/* OpenSim's quadrant rule: a c1 on the forbidden side is mirrored to the
 * allowed one (pulled towards the symmetry plane by the fan's weight). */
static int quadrant_point(const tlbf_wrap_surface *s, const double a[3], double mu,
                          double fan_weight, double c1[3], c1_derivs *D)
{
    const int k = s->quadrant_axis;
    if (k < 0 || (c1[k] < 0.0 ? -1 : 1) == s->quadrant_sign) return 0;
    c1[k] = -c1[k];
    double dfw[6];
    for (int c = 0; D && c < 6; ++c) {
        D->c1.m[k][c] = -D->c1.m[k][c];
        dfw[c] = D->fan_weight[c];
    }
    if (fan_weight < 0.0) {
        fan_weight = 1.0 - (mu - MU_BLEND_MIN) / (MU_BLEND_MAX - MU_BLEND_MIN);
        for (int c = 0; D && c < 6; ++c)
            dfw[c] = -D->mu[c] / (MU_BLEND_MAX - MU_BLEND_MIN);
    }
    if (fan_weight > 1.0) {
        fan_weight = 1.0;
        memset(dfw, 0, sizeof dfw);
    }
    if (fan_weight > 0.0) {
        double moved[3] = {c1[0], c1[1], c1[2]};
        moved[k] = c1[k] * (1.0 - fan_weight); /* towards the bisection, 0 */
        for (int c = 0; D && c < 6; ++c)
            D->c1.m[k][c] = D->c1.m[k][c] * (1.0 - fan_weight) - c1[k] * dfw[c];
        return closest_point_jac(a, moved, c1, -1, D ? &D->c1 : NULL, D ? &D->ok : NULL);
    }
    return 0;
}

/* The ellipse the plane through q (on the surface) with normal n cuts from
 * the ellipsoid, as centre o + M (cos phi, sin phi); to_circle maps a point
 * of the plane to the unit circle's coordinates. */
typedef struct plane_ellipse {
    double q[3], u[3], v[3]; /* plane point and orthonormal basis */
    double w0[2], l11, l21, l22, scale;
    double o[3], m1[3], m2[3];
} plane_ellipse;

static int plane_ellipse_make(const double a[3], const double q[3], const double n[3],
                              plane_ellipse *e)
{
    double helper[3] = {1.0, 0.0, 0.0};
    if (fabs(n[0]) > 0.6) {
        helper[0] = 0.0;
        helper[1] = 1.0;
    }
    memcpy(e->q, q, sizeof e->q);
    cross3(n, helper, e->u);
    normalize3(e->u);
    cross3(n, e->u, e->v);
    double g[2] = {0.0, 0.0}, G[3] = {0.0, 0.0, 0.0}, c = -1.0; /* G = [G0 G1; G1 G2] */
    for (int i = 0; i < 3; ++i) {
        const double d = 1.0 / (a[i] * a[i]);
        G[0] += d * e->u[i] * e->u[i];
        G[1] += d * e->u[i] * e->v[i];
        G[2] += d * e->v[i] * e->v[i];
        g[0] += d * e->u[i] * q[i];
        g[1] += d * e->v[i] * q[i];
        c += d * q[i] * q[i];
    }
    const double det = G[0] * G[2] - G[1] * G[1];
    e->w0[0] = -(G[2] * g[0] - G[1] * g[1]) / det;
    e->w0[1] = -(-G[1] * g[0] + G[0] * g[1]) / det;
    const double k = -(g[0] * e->w0[0] + g[1] * e->w0[1]) - c;
    if (!(det > 0.0 && k > 0.0)) return -1;
    e->scale = sqrt(k);
    e->l11 = sqrt(G[0]);
    e->l21 = G[1] / e->l11;
    e->l22 = sqrt(G[2] - e->l21 * e->l21);
    /* M = B sqrt(k) L^-T, L^-T = [1/l11, -l21/(l11 l22); 0, 1/l22] */
    const double m11 = e->scale / e->l11, m12 = -e->scale * e->l21 / (e->l11 * e->l22);
    const double m22 = e->scale / e->l22;
    for (int i = 0; i < 3; ++i) {
        e->o[i] = q[i] + e->w0[0] * e->u[i] + e->w0[1] * e->v[i];
        e->m1[i] = m11 * e->u[i];
        e->m2[i] = m12 * e->u[i] + m22 * e->v[i];
    }
    return 0;
}

static void to_circle(const plane_ellipse *e, const double x[3], double z[2])
{
    const double d[3] = {x[0] - e->q[0], x[1] - e->q[1], x[2] - e->q[2]};
    const double w[2] = {dot3(d, e->u) - e->w0[0], dot3(d, e->v) - e->w0[1]};
    z[0] = (e->l11 * w[0] + e->l21 * w[1]) / e->scale;
    z[1] = e->l22 * w[1] / e->scale;
}

/* The ellipse arc's length, Gauss-Legendre (8 nodes) on pieces of at most
 * pi/8: the integrand is smooth and periodic. */
static double arc_length(const plane_ellipse *e, double phi1, double sweep)
{
    static const double x[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                                0.9602898564975363};
    static const double w[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                                0.1012285362903763};
    const int pieces = 1 + (int)(fabs(sweep) / (3.14159265358979323846 / 8.0));
    const double h = sweep / pieces;
    double total = 0.0;
    for (int p = 0; p < pieces; ++p) {
        const double mid = phi1 + (p + 0.5) * h;
        for (int j = 0; j < 8; ++j) {
            const double phi = mid + 0.5 * h * (j < 4 ? -x[j] : x[j - 4]);
            const double sp = -sin(phi), cp = cos(phi);
            const double d[3] = {sp * e->m1[0] + cp * e->m2[0], sp * e->m1[1] + cp * e->m2[1],
                                 sp * e->m1[2] + cp * e->m2[2]};
            total += w[j < 4 ? j : j - 4] * sqrt(dot3(d, d));
        }
    }
    return fabs(0.5 * h * total);
}

static void ellipse_point(const plane_ellipse *e, double phi, double x[3])
{
    for (int i = 0; i < 3; ++i)
        x[i] = e->o[i] + cos(phi) * e->m1[i] + sin(phi) * e->m2[i];
}

static double distance3(const double a[3], const double b[3])
{
    const double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    return sqrt(dot3(d, d));
}

/* The whole length of one way round: the two tangents and the arc. */
static double way_length(const plane_ellipse *e, const double a[3], const double b[3],
                         const circle_wrap *w)
{
    double t1[3], t2[3];
    ellipse_point(e, w->phi1, t1);
    ellipse_point(e, w->phi1 + w->sigma * w->arc, t2);
    return distance3(a, t1) + arc_length(e, w->phi1, w->sigma * w->arc) + distance3(t2, b);
}

/* The Jacobian of a point r = b + l (a - b) of the segment's line that
 * stays on the ellipsoid (semi-axes rad) as the ends move. */
static void chord_point_jac(const double rad[3], const double a[3], const double b[3],
                            const double r[3], double l, jac36 *J)
{
    double g[3], ab[3];
    for (int i = 0; i < 3; ++i) {
        g[i] = r[i] / (rad[i] * rad[i]);
        ab[i] = a[i] - b[i];
    }
    const double den = dot3(g, ab);
    for (int j = 0; j < 3; ++j)
        for (int i = 0; i < 3; ++i) {
            J->m[i][j] = (i == j) * l - g[j] * l / den * ab[i];
            J->m[i][3 + j] = (i == j) * (1.0 - l) - g[j] * (1.0 - l) / den * ab[i];
        }
}

/* OpenSim's tests: inside (0.0001 in the ellipsoid's normalized measure),
 * ends in line with the centre, a segment that does not pierce. */
static wrap_status ellipsoid_status(const double r[3], const double a[3], const double b[3],
                                    chord *ch)
{
    double *r1 = ch->r1, *r12 = ch->r12;
    double ea = -1.0, eb = -1.0, pa[3], pb[3], f1[3], f2[3];
    for (int i = 0; i < 3; ++i) {
        ea += (a[i] / r[i]) * (a[i] / r[i]);
        eb += (b[i] / r[i]) * (b[i] / r[i]);
        pa[i] = -a[i];
        pb[i] = -b[i];
    }
    if (ea < -0.0001 || eb < -0.0001) return WRAP_INSIDE;
    normalize3(pa);
    normalize3(pb);
    if (fabs(dot3(pa, pb) - 1.0) < 0.0001) return WRAP_NONE;
    for (int i = 0; i < 3; ++i) {
        f1[i] = (a[i] - b[i]) / r[i];
        f2[i] = b[i] / r[i];
    }
    const double qa = dot3(f1, f1), qb = 2.0 * dot3(f1, f2), qc = dot3(f2, f2) - 1.0;
    const double disc = qb * qb - 4.0 * qa * qc;
    if (disc < 0.0) return WRAP_NONE;
    const double l1 = (-qb + sqrt(disc)) / (2.0 * qa), l2 = (-qb - sqrt(disc)) / (2.0 * qa);
    if (!(l1 > 0.0 && l1 < 1.0 && l2 > 0.0 && l2 < 1.0)) return WRAP_NONE;
    /* r1 near a (OpenSim's order: the fan samples from r1 to r2) */
    for (int i = 0; i < 3; ++i) {
        r1[i] = b[i] + l1 * (a[i] - b[i]);
        r12[i] = (b[i] + l2 * (a[i] - b[i])) - r1[i];
    }
    chord_point_jac(r, a, b, r1, l1, &ch->j1);
    double r2[3];
    for (int i = 0; i < 3; ++i)
        r2[i] = r1[i] + r12[i];
    chord_point_jac(r, a, b, r2, l2, &ch->j2);
    return WRAP_MANDATORY;
}

/* The weights w_a, w_b, w_c of the wrap length's change when the plane
 * through a, b and c1 tilts: each of the three moved by dP off the plane
 * changes the length by w_P (n . dP). The arc's points move with the plane
 * and stay on the surface, so a point at x moves by
 * beta = -gamma (N . n) / (N . nu) along the in-plane normal nu, gamma being
 * the plane's normal displacement there (affine: the barycentric mix of the
 * three), and the first variation of the arc is -int kappa . dx ds (the end
 * terms cancel against the straight pieces, which are tangent to the arc in
 * the plane; docs/paths.md). */
static void plane_tilt_weights(const double radii[3], const plane_ellipse *e, const double n[3],
                               double phi1, double sweep, const double a[3], const double b[3],
                               const double c[3], double w[3])
{
    static const double x[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                                0.9602898564975363};
    static const double gw[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                                 0.1012285362903763};
    const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double g11 = dot3(e1, e1), g12 = dot3(e1, e2), g22 = dot3(e2, e2);
    const double det = g11 * g22 - g12 * g12;
    const int pieces = 1 + (int)(fabs(sweep) / (3.14159265358979323846 / 8.0));
    const double h = sweep / pieces;
    w[0] = w[1] = w[2] = 0.0;
    if (!(det > 0.0)) return;
    for (int p = 0; p < pieces; ++p) {
        const double mid = phi1 + (p + 0.5) * h;
        for (int j = 0; j < 8; ++j) {
            const double phi = mid + 0.5 * h * (j < 4 ? -x[j] : x[j - 4]);
            const double cp = cos(phi), sp = sin(phi);
            double pt[3], d1[3], d2[3], nrm[3];
            for (int i = 0; i < 3; ++i) {
                pt[i] = e->o[i] + cp * e->m1[i] + sp * e->m2[i];
                d1[i] = -sp * e->m1[i] + cp * e->m2[i];
                d2[i] = -(cp * e->m1[i] + sp * e->m2[i]);
                nrm[i] = pt[i] / (radii[i] * radii[i]);
            }
            normalize3(nrm);
            const double speed2 = dot3(d1, d1), speed = sqrt(speed2);
            const double along = dot3(d2, d1) / speed2;
            double kappa[3];
            for (int i = 0; i < 3; ++i)
                kappa[i] = (d2[i] - along * d1[i]) / speed2;
            const double nk = dot3(nrm, kappa);
            if (!(fabs(nk) > 0.0)) continue;
            const double f = gw[j < 4 ? j : j - 4] * 0.5 * fabs(h) * speed * dot3(nrm, n) *
                dot3(kappa, kappa) / nk;
            const double d[3] = {pt[0] - a[0], pt[1] - a[1], pt[2] - a[2]};
            const double r1 = dot3(e1, d), r2 = dot3(e2, d);
            const double lb = (g22 * r1 - g12 * r2) / det, lc = (g11 * r2 - g12 * r1) / det;
            w[0] += f * (1.0 - lb - lc);
            w[1] += f * lb;
            w[2] += f * lc;
        }
    }
}

/* The length's gradient beyond the unit tension: the plane's tilt, with
 * c1's dependence on the ends through OpenSim's method (J), in ground. */
static void tilt_gradient(const double radii[3], const plane_ellipse *e, const double n[3],
                          wrap_arc *arc, const double a[3], const double b[3], const double c1[3],
                          const jac36 *J, const tlbf_pose *pose)
{
    double w[3], ga[3], gb[3];
    plane_tilt_weights(radii, e, n, arc->phi1, arc->sweep, a, b, c1, w);
    for (int j = 0; j < 3; ++j) {
        double ca = 0.0, cb = 0.0; /* (dc1/da)^T n, (dc1/db)^T n */
        for (int i = 0; i < 3; ++i) {
            ca += J->m[i][j] * n[i];
            cb += J->m[i][3 + j] * n[i];
        }
        ga[j] = w[0] * n[j] + w[2] * ca;
        gb[j] = w[1] * n[j] + w[2] * cb;
    }
    for (int i = 0; i < 3; ++i) { /* d/dx_G = R d/dx_S */
        arc->grad_a[i] = pose->R[i] * ga[0] + pose->R[i + 3] * ga[1] + pose->R[i + 6] * ga[2];
        arc->grad_b[i] = pose->R[i] * gb[0] + pose->R[i + 3] * gb[1] + pose->R[i + 6] * gb[2];
    }
}

wrap_status wrap_line_ellipsoid(const tlbf_wrap_surface *s, const tlbf_pose *pose,
                                const double ag[3], const double bg[3], wrap_arc *arc)
{
    double a[3], b[3], c1[3], fan_weight, mu;
    int c1_side;
    chord ch;
    c1_derivs D;
    D.ok = 1;
    jac_zero(&D.c1);
    wrap_to_surface(pose, ag, a);
    wrap_to_surface(pose, bg, b);
    const wrap_status status = ellipsoid_status(s->radii, a, b, &ch);
    if (status != WRAP_MANDATORY) return status;
    if (method_point(s, s->radii, &ch, c1, &fan_weight, &mu, &c1_side, &D) ||
        quadrant_point(s, s->radii, mu, fan_weight, c1, &D))
        return WRAP_FAILED;
    /* the plane through a, b and c1 */
    const double ab[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    const double ac[3] = {a[0] - c1[0], a[1] - c1[1], a[2] - c1[2]};
    double n[3];
    cross3(ab, ac, n);
    if (normalize3(n) <= 1e-14 * sqrt(dot3(ab, ab) * dot3(ac, ac))) return WRAP_FAILED;
    plane_ellipse e;
    if (plane_ellipse_make(s->radii, c1, n, &e)) return WRAP_FAILED;
    double za[2], zb[2], zc[2];
    to_circle(&e, a, za);
    to_circle(&e, b, zb);
    to_circle(&e, c1, zc);
    circle_wrap w;
    wrap_circle_through(za, zb, 1.0, zc, &w);
    if (!c1_side) { /* the shorter of the two ways round */
        circle_wrap other;
        const double dx = zb[0] - za[0], dy = zb[1] - za[1], dd = dx * dx + dy * dy;
        const double f = 2.0 * ((zc[0] - za[0]) * dx + (zc[1] - za[1]) * dy) / dd;
        const double mirror[2] = {2.0 * za[0] + f * dx - zc[0], 2.0 * za[1] + f * dy - zc[1]};
        wrap_circle_through(za, zb, 1.0, mirror, &other);
        if (way_length(&e, a, b, &other) < way_length(&e, a, b, &w)) w = other;
    }
    memset(arc, 0, sizeof *arc);
    memcpy(arc->e1, e.m1, sizeof e.m1);
    memcpy(arc->e2, e.m2, sizeof e.m2);
    memcpy(arc->o, e.o, sizeof e.o);
    arc->radius = 1.0; /* x(u) = o + M (cos, sin) */
    arc->phi1 = w.phi1;
    arc->sweep = w.sigma * w.arc;
    arc->length = arc_length(&e, arc->phi1, arc->sweep);
    wrap_arc_point(arc, pose, 0.0, arc->t1);
    wrap_arc_point(arc, pose, 1.0, arc->t2);
    if (D.ok) tilt_gradient(s->radii, &e, n, arc, a, b, c1, &D.c1, pose);
    return status;
}
