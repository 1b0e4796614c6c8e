/* qp_sphere_geom.c - the sphere method's geometry (docs/qp.md): facet
 * access (rows of A, bounds, the literal variant's slabs), in-subspace unit
 * normals and the projector on null(Aeq) (never formed), distances, touching
 * sets, rates along a direction, the exact line search of the inscribed-ball
 * radius, and the Gram systems of touching normals. Used by qp_sphere.c only;
 * calls only qp_problem.c (H x) and LAPACK. Written by hand: no library
 * implements the sphere method. */
#include "qp_internal.h"

#include <lapacke.h>
#include <math.h>
#include <string.h>

/* facet i: g_i^T v (slabs: i >= mall; k-th slab pair) */
double sph_f_dot(const sph_ctx *c, int i, const double *v)
{
    if (i < c->mall) return qp_con_dot(c->p, i, v);
    const tlbf_qp_problem *p = c->p;
    int k = i - c->mall, sign = 1;
    if (k >= p->m_eq) {
        k -= p->m_eq;
        sign = -1;
    }
    double s = 0.0;
    for (int j = 0; j < p->n; ++j)
        s += p->Aeq[k + (size_t)j * p->ldaeq] * v[j];
    return sign * s;
}

double sph_f_h(const sph_ctx *c, int i)
{
    if (i < c->mall) return qp_con_h(c->p, i);
    int k = i - c->mall;
    const tlbf_qp_problem *p = c->p;
    if (k < p->m_eq) return p->beq[k] - c->s->slab[k];
    k -= p->m_eq;
    return -(p->beq[k] + c->s->slab[k]);
}

void sph_f_axpy(const sph_ctx *c, int i, double a, double *y)
{
    if (i < c->mall) {
        qp_con_axpy(c->p, i, a, y);
        return;
    }
    const tlbf_qp_problem *p = c->p;
    int k = i - c->mall;
    if (k >= p->m_eq) {
        k -= p->m_eq;
        a = -a;
    }
    for (int j = 0; j < p->n; ++j)
        y[j] += a * p->Aeq[k + (size_t)j * p->ldaeq];
}

/* v <- P v (exact variant: remove the range(Aeq^T) part) */
void sph_project(const sph_ctx *c, double *v)
{
    if (c->literal || c->re == 0) return;
    const int n = c->n;
    for (int k = 0; k < c->re; ++k) {
        const double *q = c->s->Q + (size_t)k * n;
        double t = 0.0;
        for (int j = 0; j < n; ++j)
            t += q[j] * v[j];
        for (int j = 0; j < n; ++j)
            v[j] -= t * q[j];
    }
}

double sph_dot(const double *a, const double *b, int n)
{
    double s = 0.0;
    for (int i = 0; i < n; ++i)
        s += a[i] * b[i];
    return s;
}

double sph_nrm2(const double *a, int n)
{
    return sqrt(sph_dot(a, a, n));
}

/* x += alpha y */
void sph_axpy(double *x, double a, const double *y, int n)
{
    for (int j = 0; j < n; ++j)
        x[j] += a * y[j];
}

/* bound facets: variable index and sign of g (lower +1, upper -1); -1 otherwise */
int sph_bound_var(const sph_ctx *c, int i, double *sg)
{
    int mi = c->p->m_ineq;
    if (i < mi || i >= c->mall) return -1;
    i -= mi;
    if (i < c->n) {
        *sg = 1.0;
        return i;
    }
    *sg = -1.0;
    return i - c->n;
}

/* stored unit normal of a row of A or a slab */
const double *sph_stored_normal(const sph_ctx *c, int i)
{
    int k = i < c->p->m_ineq ? i : c->p->m_ineq + (i - c->mall);
    return c->s->Ng + (size_t)k * c->n;
}

/* out += a n_i (n_i the in-subspace unit normal of facet i) */
void sph_normal_axpy(const sph_ctx *c, int i, double a, double *out)
{
    double sg;
    int j = sph_bound_var(c, i, &sg);
    if (j >= 0) {
        a *= sg / c->s->nrm[i];
        if (c->pexp) {
            /* P e_j = e_j - Q1 (row j of Q1)^T */
            const double *Q = c->s->Q;
            const int n = c->n;
            out[j] += a;
            for (int k = 0; k < c->re; ++k)
                sph_axpy(out, -a * Q[j + (size_t)k * n], Q + (size_t)k * n, n);
        } else
            out[j] += a;
        return;
    }
    sph_axpy(out, a, sph_stored_normal(c, i), c->n);
}

void sph_unit_normal(const sph_ctx *c, int i, double *out)
{
    memset(out, 0, sizeof(double) * (size_t)c->n);
    sph_normal_axpy(c, i, 1.0, out);
}

/* n_i^T n_j */
double sph_ndot(const sph_ctx *c, int i, int j)
{
    double si, sj;
    int a = sph_bound_var(c, i, &si), b = sph_bound_var(c, j, &sj);
    if (a >= 0 && b >= 0) {
        double pab = a == b;
        if (c->pexp)
            for (int k = 0; k < c->re; ++k)
                pab -= c->s->Q[a + (size_t)k * c->n] * c->s->Q[b + (size_t)k * c->n];
        return si * sj * pab / (c->s->nrm[i] * c->s->nrm[j]);
    }
    if (a < 0) return sph_f_dot(c, j, sph_stored_normal(c, i)) / c->s->nrm[j];
    return sph_f_dot(c, i, sph_stored_normal(c, j)) / c->s->nrm[i];
}

/* y = H x, O(n) for a diagonal H */
void sph_hmul(const sph_ctx *c, const double *x, double *y)
{
    if (!c->hd) {
        qp_hmul(c->p, x, y);
        return;
    }
    for (int j = 0; j < c->n; ++j)
        y[j] = c->hd[j] * x[j];
}

/* gz = P (H x + f) */
void sph_grad(const sph_ctx *c, const double *x, double *gz)
{
    sph_hmul(c, x, gz);
    if (c->p->f)
        for (int j = 0; j < c->n; ++j)
            gz[j] += c->p->f[j];
    sph_project(c, gz);
}

double sph_yhy(const sph_ctx *c, const double *y)
{
    if (!c->p->H) return sph_dot(y, y, c->n);
    sph_hmul(c, y, c->s->hv);
    return sph_dot(y, c->s->hv, c->n);
}

/* g_i^T v for a facet in use, specialised for bounds (the hot loop) */
double sph_fdot_fast(const sph_ctx *c, int i, const double *v)
{
    int mi = c->p->m_ineq;
    if (i >= mi && i < c->mall) {
        int j = i - mi;
        return j < c->n ? v[j] : -v[j - c->n];
    }
    return sph_f_dot(c, i, v);
}

/* distances of x to every facet in use; returns delta (min distance) */
double sph_distances(const sph_ctx *c, const double *x)
{
    qp_sphere *s = c->s;
    double delta = INFINITY;
    for (int t = 0; t < s->nfl; ++t) {
        int i = s->fl[t];
        double d = (sph_fdot_fast(c, i, x) - s->fhv[i]) / s->nrm[i];
        s->dist[i] = d;
        if (d < delta) delta = d;
    }
    return delta;
}

/* touching set T(x) (relative tolerance), at most tmax facets; s->nt_all
 * counts them all and s->t_tol is the tolerance used */
int sph_touching(const sph_ctx *c, double delta, double scale)
{
    qp_sphere *s = c->s;
    double tol = 1e-9 * fmax(scale, fabs(delta)) + 1e-14;
    int nt = 0, all = 0;
    /* rows and slabs first: when the set is capped, the few structural facets
     * (where an infeasibility certificate lives) are kept before the bounds */
    for (int pass = 0; pass < 2; ++pass)
        for (int t = 0; t < s->nfl; ++t) {
            int i = s->fl[t];
            double sg;
            if ((sph_bound_var(c, i, &sg) >= 0) != pass || !(s->dist[i] <= delta + tol)) continue;
            if (nt < s->tmax) s->T[nt++] = i;
            ++all;
        }
    s->nt_all = all;
    s->t_tol = delta + tol;
    return nt;
}

/* rates of change of every facet distance along y */
void sph_rates(const sph_ctx *c, const double *y)
{
    qp_sphere *s = c->s;
    for (int t = 0; t < s->nfl; ++t) {
        int i = s->fl[t];
        s->rate[i] = sph_fdot_fast(c, i, y) / s->nrm[i];
    }
}

/* (68): distance to the boundary along y (sph_rates() done); INFINITY if none */
double sph_step_to_boundary(const sph_ctx *c)
{
    qp_sphere *s = c->s;
    double sig = INFINITY;
    for (int t = 0; t < s->nfl; ++t) {
        int i = s->fl[t];
        if (s->rate[i] >= 0.0) continue;
        double a = fmax(0.0, s->dist[i]) / -s->rate[i];
        if (a < sig) sig = a;
    }
    return sig;
}

/* max over alpha in [0, amax] of delta(x + alpha y) = min_i dist_i + alpha rate_i
 * (dist, rate filled) by walking the breakpoints of the concave envelope;
 * among the maximizers the largest alpha. Returns alpha*, and the new delta.
 * O(facets) per breakpoint: used when no facet decreases along y. */
static double envelope_walk(const sph_ctx *c, double amax, double *delta_out)
{
    qp_sphere *s = c->s;
    const int *fl = s->fl, nfl = s->nfl;
    const double *dist = s->dist, *rate = s->rate;
    double a = 0.0;
    s->unbounded = 0;
    for (int guard = 0; guard < nfl + 2; ++guard) {
        /* value and right slope of the envelope at a */
        double v = INFINITY;
        for (int t = 0; t < nfl; ++t) {
            double val = dist[fl[t]] + a * rate[fl[t]];
            if (val < v) v = val;
        }
        double tol = 1e-12 * fmax(1.0, fabs(v));
        double slope = INFINITY;
        for (int t = 0; t < nfl; ++t) {
            int i = fl[t];
            if (dist[i] + a * rate[i] <= v + tol && rate[i] < slope) slope = rate[i];
        }
        if (slope < -1e-15) {
            *delta_out = v;
            return a;
        }
        /* next crossing of a lower-slope facet */
        double b = INFINITY;
        for (int t = 0; t < nfl; ++t) {
            int i = fl[t];
            if (rate[i] >= slope - 1e-15) continue;
            double tt = a + (dist[i] + a * rate[i] - v) / (slope - rate[i]);
            if (tt > a && tt < b) b = tt;
        }
        if (!(b < amax)) {
            double aa = isfinite(amax) ? amax : a;
            c->s->unbounded = !isfinite(amax) && slope > 0;
            if (c->s->unbounded) /* delta grows without end: go to delta = |v| + 1 > 0 */
                aa = a + (fabs(v) + 1.0) / slope;
            double vv = INFINITY;
            for (int t = 0; t < nfl; ++t)
                vv = fmin(vv, dist[fl[t]] + aa * rate[fl[t]]);
            *delta_out = vv;
            return aa;
        }
        a = b;
    }
    *delta_out = NAN;
    return a;
}

/* the lower envelopes of the decreasing facets (D, rate < -1e-15) and of the
 * others (U) at a: their values and the facets attaining them */
static void envelopes(const sph_ctx *c, double a, double *D, int *p, double *U, int *q)
{
    const qp_sphere *s = c->s;
    *D = *U = INFINITY;
    *p = *q = -1;
    for (int t = 0; t < s->nfl; ++t) {
        int i = s->fl[t];
        double v = s->dist[i] + a * s->rate[i];
        if (s->rate[i] < -1e-15) {
            if (v < *D) {
                *D = v;
                *p = i;
            }
        } else if (v < *U || (v == *U && *q >= 0 && s->rate[i] < s->rate[*q])) {
            *U = v;
            *q = i;
        }
    }
}

/* max over alpha in [0, amax] of delta(x + alpha y) (dist, rate filled; an
 * unlimited search flattens rounding-level rates, below). delta = min(D, U)
 * with D strictly decreasing and U nondecreasing, so the maximizer is where
 * D = U: found by crossing the active lines of D and U, safeguarded by a
 * bisection bracket, O(facets) per step and few steps (the breakpoint walk
 * costs O(facets) per breakpoint, O(facets^2) per search). Returns alpha*, and
 * the new delta. */
double sph_envelope_max(const sph_ctx *c, double amax, double *delta_out)
{
    qp_sphere *s = c->s;
    double D, U;
    int p, q;
    s->unbounded = 0;
    if (!isfinite(amax)) {
        /* an unlimited search (Phase-I) first sets rates within 1e-12 of zero
         * to zero: a rate is a unit normal along a unit y, so such a rate is
         * the rounding of a normal orthogonal to y, and following it (as an
         * unbounded radius, or a crossing with a facet as flat) stepped ~1/rate,
         * 1e17 to 1e37, to a point whose distances are rounding noise
         * (docs/fuzzing.md) */
        for (int t = 0; t < s->nfl; ++t)
            if (fabs(s->rate[s->fl[t]]) <= 1e-12) s->rate[s->fl[t]] = 0.0;
    }
    envelopes(c, 0.0, &D, &p, &U, &q);
    if (p < 0) /* nothing decreases: the walk handles flat and unbounded cases */
        return envelope_walk(c, amax, delta_out);
    /* a decreasing facet active at 0 (to the walk's tie tolerance): the max */
    if (q < 0 || D <= U + 1e-12 * fmax(1.0, fabs(U))) {
        *delta_out = fmin(D, U);
        return 0.0;
    }
    double lo = 0.0, hi = amax;
    if (isfinite(amax)) {
        envelopes(c, amax, &D, &p, &U, &q);
        if (D > U) {
            *delta_out = U;
            return amax;
        }
        envelopes(c, 0.0, &D, &p, &U, &q);
    }
    int plo = p, qlo = q;
    for (int it = 0; it < 200; ++it) {
        /* the crossing of the active lines at lo */
        const double *dist = s->dist, *rate = s->rate;
        double a = (dist[qlo] - dist[plo]) / (rate[plo] - rate[qlo]);
        if (!(a > lo && a < hi)) a = isfinite(hi) ? 0.5 * (lo + hi) : 2.0 * lo + 1.0;
        envelopes(c, a, &D, &p, &U, &q);
        if (fabs(D - U) <= 1e-13 * fmax(1.0, fabs(U))) { /* on the crossing */
            *delta_out = fmin(D, U);
            return a;
        }
        if (D > U) {
            lo = a;
            plo = p;
            qlo = q;
            continue;
        }
        hi = a;
        /* the same two lines active at both ends: their crossing is exact */
        double x = (dist[qlo] - dist[plo]) / (rate[plo] - rate[qlo]);
        if ((p == plo && q == qlo) || hi - lo <= 1e-15 * fmax(1.0, hi)) {
            double ax = x >= lo && x <= hi ? x : 0.5 * (lo + hi);
            envelopes(c, ax, &D, &p, &U, &q);
            *delta_out = fmin(D, U);
            return ax;
        }
    }
    envelopes(c, lo, &D, &p, &U, &q);
    *delta_out = fmin(D, U);
    return lo;
}

/* Solve the Gram system G c = rhs (k x k, symmetric PSD): Cholesky when G is
 * safely definite, else the pseudo-inverse through the eigen-decomposition */
int sph_gram_solve(qp_sphere *s, int k, double *rhs)
{
    memcpy(s->Gv, s->G, sizeof(double) * (size_t)k * k);
    if (LAPACKE_dpotrf_work(LAPACK_COL_MAJOR, 'L', k, s->Gv, k) == 0) {
        double dmin = INFINITY, dmax = 0.0;
        for (int a = 0; a < k; ++a) {
            double dv = fabs(s->Gv[a + (size_t)a * k]);
            dmin = fmin(dmin, dv);
            dmax = fmax(dmax, dv);
        }
        /* well-conditioned pivots (the common case, and k^3/3 flops instead of
         * an eigen-decomposition's ~9 k^3) */
        if (dmin > 1e-5 * dmax) {
            LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', k, 1, s->Gv, k, rhs, k);
            return 0;
        }
    }
    memcpy(s->Gv, s->G, sizeof(double) * (size_t)k * k);
    if (LAPACKE_dsyev_work(LAPACK_COL_MAJOR, 'V', 'L', k, s->Gv, k, s->Gev, s->lwork, s->lwork_n) !=
        0)
        return -1;
    double emax = fabs(s->Gev[k - 1]);
    for (int a = 0; a < k; ++a) {
        double t = 0.0;
        for (int i = 0; i < k; ++i)
            t += s->Gv[i + (size_t)a * k] * rhs[i];
        s->cw[a] = s->Gev[a] > 1e-11 * emax ? t / s->Gev[a] : 0.0;
    }
    for (int i = 0; i < k; ++i) {
        double t = 0.0;
        for (int a = 0; a < k; ++a)
            t += s->Gv[i + (size_t)a * k] * s->cw[a];
        rhs[i] = t;
    }
    return 0;
}

/* Gram of the touching normals (and optionally -gz as the last row/col),
 * into s->G (k x k) with k = nt (+1). gz lies in range(P). */
int sph_build_gram(const sph_ctx *c, int nt, const double *gz, int with_grad)
{
    qp_sphere *s = c->s;
    int k = nt + (with_grad ? 1 : 0);
    for (int a = 0; a < nt; ++a) {
        int i = s->T[a];
        for (int b = a; b < nt; ++b) {
            double v = a == b ? 1.0 : sph_ndot(c, i, s->T[b]);
            s->G[a + (size_t)b * k] = s->G[b + (size_t)a * k] = v;
        }
        if (with_grad) {
            double v = -sph_fdot_fast(c, i, gz) / s->nrm[i];
            s->G[a + (size_t)nt * k] = s->G[nt + (size_t)a * k] = v;
        }
    }
    if (with_grad) s->G[nt + (size_t)nt * k] = sph_dot(gz, gz, c->n);
    return k;
}

/* y = sum_a coef[a] n_{T[a]} (+ coef[nt] (-gz)): the bound normals are added
 * as e_j and projected once at the end (P is idempotent and the stored normals
 * and gz lie in range(P)), O(n (rows + re)) instead of O(n re) per bound */
void sph_combine(const sph_ctx *c, int nt, const double *coef, const double *gz, int with_grad,
                 double *y)
{
    memset(y, 0, sizeof(double) * (size_t)c->n);
    int bounds = 0;
    for (int a = 0; a < nt; ++a) {
        int i = c->s->T[a];
        double sg;
        int j = sph_bound_var(c, i, &sg);
        if (j >= 0) {
            y[j] += coef[a] * sg / c->s->nrm[i];
            bounds = 1;
        } else
            sph_normal_axpy(c, i, coef[a], y);
    }
    if (bounds && c->pexp) sph_project(c, y);
    if (with_grad) sph_axpy(y, -coef[nt], gz, c->n);
}
