/* qp_sphere.c - Murty's sphere method for the effort QP (docs/math.md §8), as the
 * chapter describes it (De Sapio, Khatib & Delp 2012, §3.3), with Murty's
 * SM-7-3 for what the chapter leaves out. Written by hand: no library
 * implements the sphere method. Dense linear algebra goes through LAPACKE.
 *
 * Geometry. Every inequality (rows of A, finite bounds) is a facet
 * g_i^T x >= h_i (qp_internal.h). Two treatments of Aeq x = beq:
 *   exact (default)  the polytope K is the box-and-rows polytope inside the
 *                    affine set {Aeq x = beq}; every direction lies in
 *                    null(Aeq) (projector P = I - Q1 Q1^T, Q1 an orthonormal
 *                    basis of range(Aeq^T) from a pivoted QR, computed once per
 *                    solve), and distances use the in-subspace normals
 *                    n_i = P g_i / ||P g_i|| (docs/math.md §8.7).
 *   literal          eqs. (59)-(60): each equality becomes the slab
 *                    |Aeq_k x - beq_k| <= eps ||Aeq_k|| (half-width eps in x),
 *                    P = I; reproduces the chapter, stalls as §8.7 reports.
 *
 * One iteration (docs/math.md §8.4-8.6): centering from x by LSFN (line searches
 * along facet normals satisfying (64) and (65)) and LSCPD (directions (66)
 * and (67)), each line search maximizing the inscribed-ball radius delta
 * exactly (delta is concave piecewise linear along a line: we walk its
 * breakpoints); then the descent steps D1 (-grad), D2 (path of centres),
 * D3 (gradient projected on each touching facet, eq. 69), D4 (their average,
 * eq. 70), D5.1 (D3 from the near touching points, eq. 71); each goes to the
 * boundary (68), or to the ray's minimum (quadratic refinement, exact
 * variant), pulled back by a relative eps; the best point starts the next
 * iteration. Stop when the objective decrease over an iteration is <= tol.
 *
 * Phase-I (the chapter does not say how x_i is found) [ASM, documented in
 * docs/qp.md]: start from the projection of the box centre on the affine set
 * and climb delta by the same exact line search along the minimum-norm
 * direction that raises every touching facet at unit rate (the LSCPD (66)
 * direction without the objective row). It stops at an interior point, or at
 * the maximum of delta; a maximum delta < 0 proves the problem infeasible
 * (no point of the affine set is inside every facet).
 *
 * Before Phase-I the chapter's trivial check runs: the minimizer over the
 * affine set alone (for the effort QP the least-norm activation (47)) is
 * returned when it satisfies every inequality.
 *
 * Polish (exact variant, docs/math.md §8.6): guess the active set from the final
 * sphere point, solve the equality-constrained QP on it, and continue as a
 * primal active-set method from the (feasible) sphere point until the KKT
 * signs are right; the polished point is returned when it passes, else the
 * sphere point with least-squares multipliers. */
#include "qp_internal.h"

#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

qp_sphere *qp_sphere_alloc(int n, int mi, int me, tlbf_error *err)
{
    qp_sphere *s = qp_calloc(1, sizeof *s, err);
    if (!s) return NULL;
    s->n = n;
    s->mi = mi;
    s->me = me;
    s->mf = mi + 2 * n + 2 * me;
    s->tmax = s->mf < 64 ? s->mf : 64; /* touching facets may exceed n (degenerate) */
    size_t v = (size_t)n + 1, mf = (size_t)s->mf + 1, t1 = (size_t)s->tmax + 2;
    qp_allocs a = {err, 0};
    s->Q = qp_take(&a, (size_t)n * (me + 1), sizeof(double));
    s->Rq = qp_take(&a, (size_t)(me + 1) * (me + 1), sizeof(double));
    s->tau = qp_take(&a, (size_t)me + 1, sizeof(double));
    s->jpvt = qp_take(&a, (size_t)me + 1, sizeof(int));
    s->nrm = qp_take(&a, mf, sizeof(double));
    s->slab = qp_take(&a, (size_t)me + 1, sizeof(double));
    s->on = qp_take(&a, mf, sizeof(int));
    s->fl = qp_take(&a, mf, sizeof(int));
    s->fhv = qp_take(&a, mf, sizeof(double));
    s->Ng = qp_take(&a, ((size_t)mi + 2 * (size_t)me + 1) * n, sizeof(double));
    s->dist = qp_take(&a, mf, sizeof(double));
    s->rate = qp_take(&a, mf, sizeof(double));
    s->T = qp_take(&a, mf, sizeof(int));
    double **vecs[] = {&s->x,   &s->xr, &s->xr_prev, &s->gz, &s->y,   &s->c, &s->best,
                       &s->ntp, &s->gn, &s->hv,      &s->nj, &s->xln, &s->c0};
    for (size_t k = 0; k < sizeof vecs / sizeof vecs[0]; ++k)
        *vecs[k] = qp_take(&a, v, sizeof(double));
    s->G = qp_take(&a, t1 * t1, sizeof(double));
    s->Gv = qp_take(&a, t1 * t1, sizeof(double));
    s->Gev = qp_take(&a, t1, sizeof(double));
    s->rhs1 = qp_take(&a, t1, sizeof(double));
    s->rhs2 = qp_take(&a, t1, sizeof(double));
    s->cw = qp_take(&a, t1, sizeof(double));
    s->lwork_n = 64 * ((int)t1 + n + me + 8);
    s->lwork = qp_take(&a, (size_t)s->lwork_n, sizeof(double));
    s->W = qp_take(&a, (size_t)mi + 2 * (size_t)n, sizeof(int));
    s->W1 = qp_take(&a, (size_t)mi + 2 * (size_t)n, sizeof(int));
    s->lb1 = qp_take(&a, v, sizeof(double));
    s->ub1 = qp_take(&a, v, sizeof(double));
    s->b1 = qp_take(&a, (size_t)mi + 1, sizeof(double));
    s->zero_eq = qp_take(&a, (size_t)me + 1, sizeof(double));
    const int s1_failed = tlbf_qp_solution_alloc(&s->s1, n, mi, me, err) != 0;
    s->gmn = qp_gi_alloc(s->tmax, 0, 1, err);
    const int bd_failed = qp_boxdual_alloc(&s->bd, n, me, mi, err) != 0;
    s->gfb = qp_gi_alloc(n, mi, me, err);
    tlbf_qp_options_default(&s->omn);
    const int bad = s->gmn && tlbf_qp_solution_alloc(&s->smn, s->tmax, 0, 1, err);
    s->Hmn = qp_take(&a, t1 * t1, sizeof(double));
    s->Lmn = qp_take(&a, t1 * t1, sizeof(double));
    s->onesmn = qp_take(&a, t1, sizeof(double));
    s->zerosmn = qp_take(&a, t1, sizeof(double));
    if (s->onesmn)
        for (size_t k = 0; k < t1; ++k)
            s->onesmn[k] = 1.0;
    if (a.failed || bad || bd_failed || s1_failed || !s->gmn || !s->gfb) {
        qp_sphere_free(s);
        return NULL;
    }
    return s;
}

void qp_sphere_free(qp_sphere *s)
{
    if (!s) return;
    free(s->Q);
    free(s->Rq);
    free(s->tau);
    free(s->jpvt);
    free(s->nrm);
    free(s->slab);
    free(s->on);
    free(s->fl);
    free(s->fhv);
    free(s->Ng);
    free(s->dist);
    free(s->rate);
    free(s->T);
    double *vecs[] = {s->x,   s->xr, s->xr_prev, s->gz, s->y,   s->c, s->best,
                      s->ntp, s->gn, s->hv,      s->nj, s->xln, s->c0};
    for (size_t k = 0; k < sizeof vecs / sizeof vecs[0]; ++k)
        free(vecs[k]);
    free(s->G);
    free(s->Gv);
    free(s->Gev);
    free(s->rhs1);
    free(s->rhs2);
    free(s->cw);
    free(s->lwork);
    free(s->W);
    free(s->W1);
    free(s->lb1);
    free(s->ub1);
    free(s->b1);
    free(s->zero_eq);
    if (s->s1.x) tlbf_qp_solution_free(&s->s1);
    qp_gi_free(s->gmn);
    qp_gi_free(s->gfb);
    if (s->bd.nu) qp_boxdual_free(&s->bd);
    if (s->smn.x) tlbf_qp_solution_free(&s->smn);
    free(s->Hmn);
    free(s->Lmn);
    free(s->onesmn);
    free(s->zerosmn);
    free(s);
}

/* ------------------------------------------------------------ Phase-I */

/* The steepest-ascent direction of delta at x: the min-norm point y of the
 * convex hull of the touching normals (Wolfe's problem: min ||N c||^2 over the
 * simplex, solved by the reference active-set solver on |T| variables).
 * Returns ||y|| (y unnormalized); ||y|| = 0 certifies that delta is at its
 * maximum (sum c_i n_i = 0 with c >= 0: no direction raises every touching
 * facet); negative on failure. */
static double minnorm_direction(const sph_ctx *c, int nt, double *y)
{
    qp_sphere *s = c->s;
    int k = sph_build_gram(c, nt, NULL, 0);
    double dmax = 0.0;
    for (int a = 0; a < k; ++a)
        dmax = fmax(dmax, s->G[a + (size_t)a * k]);
    for (int b = 0; b < k; ++b)
        for (int a = 0; a < k; ++a)
            s->Hmn[a + (size_t)b * k] = s->G[a + (size_t)b * k] + (a == b ? 1e-12 * dmax : 0.0);
    memcpy(s->Lmn, s->Hmn, sizeof(double) * (size_t)k * k);
    if (LAPACKE_dpotrf_work(LAPACK_COL_MAJOR, 'L', k, s->Lmn, k) != 0) return -1.0;
    double one = 1.0;
    tlbf_qp_problem mp = {.n = k,
                          .m_eq = 1,
                          .H = s->Hmn,
                          .ldh = k,
                          .Aeq = s->onesmn,
                          .ldaeq = 1,
                          .beq = &one,
                          .lb = s->zerosmn,
                          .lda = 1};
    tlbf_qp_solution *sm = &s->smn;
    qp_gi_solve(s->gmn, s->Lmn, &s->omn, &mp, sm, NULL);
    if (sm->status != TLBF_QP_OPTIMAL) return -1.0;
    sph_combine(c, nt, sm->x, NULL, 0, y);
    return sph_nrm2(y, c->n);
}

/* The unit-rate direction over ALL touching facets (exact variant), when they
 * are more than tmax: min ||y|| s.t. Aeq y = 0 and g_i^T y = nrm_i on every
 * touching facet, an EQP whose bound rows just fix coordinates of y: O(n (m_eq
 * + rows)^2) whatever the number of touching bounds. y is normalized; returns
 * 1 when it raises every touching facet. */
static int unit_rate_all(const sph_ctx *c, qp_eqp *e, double *y)
{
    qp_sphere *s = c->s;
    const tlbf_qp_problem *p = c->p;
    const int n = c->n, mi = p->m_ineq;
    for (int j = 0; j < n; ++j) {
        s->lb1[j] = -INFINITY;
        s->ub1[j] = INFINITY;
    }
    memset(s->W1, 0, sizeof(int) * (size_t)c->mall);
    for (int t = 0; t < s->nfl; ++t) {
        int i = s->fl[t];
        if (s->dist[i] > s->t_tol) continue;
        s->W1[i] = 1;
        if (i < mi)
            s->b1[i] = -s->nrm[i]; /* g_i = -A_i */
        else if (i < mi + n)
            s->lb1[i - mi] = s->nrm[i];
        else
            s->ub1[i - mi - n] = -s->nrm[i];
    }
    tlbf_qp_problem q = {.n = n,
                         .m_ineq = mi,
                         .m_eq = p->m_eq,
                         .A = p->A,
                         .lda = p->lda,
                         .b = s->b1,
                         .Aeq = p->Aeq,
                         .ldaeq = p->ldaeq,
                         .beq = s->zero_eq,
                         .lb = s->lb1,
                         .ub = s->ub1,
                         .ldh = n};
    const double *hd = e->hd;
    e->hd = NULL;
    int rc = qp_eqp_solve(e, &q, s->W1, y, &s->s1);
    e->hd = hd;
    double yn = sph_nrm2(y, n);
    if (rc || !(yn > 1e-300)) return 0;
    for (int j = 0; j < n; ++j)
        y[j] /= yn;
    sph_rates(c, y);
    for (int t = 0; t < s->nfl; ++t)
        if (s->dist[s->fl[t]] <= s->t_tol && s->rate[s->fl[t]] <= 1e-12) return 0;
    return 1;
}

/* returns the final delta (x updated); *certified = 1 when delta stopped at
 * its maximum (so delta < 0 proves infeasibility) */
static double phase_one(const sph_ctx *c, qp_eqp *e, double *x, double scale, int maxit,
                        int *certified)
{
    qp_sphere *s = c->s;
    double delta = sph_distances(c, x);
    int force_minnorm = 0;
    *certified = 0;
    for (int it = 0; it < maxit; ++it) {
        int nt = sph_touching(c, delta, scale);
        if (nt == 0) break;
        /* first the LSCPD-like direction raising every touching facet at unit
         * rate; if that is no ascent (dependent touching normals), the
         * steepest ascent */
        int ascent = 0;
        const int capped = s->nt_all > nt;
        if (capped && !c->literal && !force_minnorm) ascent = unit_rate_all(c, e, s->y);
        int k = sph_build_gram(c, nt, NULL, 0);
        for (int a = 0; a < k; ++a)
            s->rhs1[a] = 1.0;
        if (!ascent && !force_minnorm && sph_gram_solve(s, k, s->rhs1) == 0) {
            sph_combine(c, nt, s->rhs1, NULL, 0, s->y);
            double yn = sph_nrm2(s->y, c->n);
            if (yn > 1e-300) {
                for (int j = 0; j < c->n; ++j)
                    s->y[j] /= yn;
                sph_rates(c, s->y);
                ascent = 1;
                for (int a = 0; a < nt; ++a)
                    if (s->rate[s->T[a]] <= 1e-12) ascent = 0;
            }
        }
        if (!ascent) {
            double yn = minnorm_direction(c, nt, s->y);
            if (yn < 0) break;
            if (yn <= 1e-10) {
                /* 0 in the hull of (a subset of) the touching normals: no
                 * direction raises delta, valid for a capped set too */
                *certified = 1;
                break;
            }
            for (int j = 0; j < c->n; ++j)
                s->y[j] /= yn;
            sph_rates(c, s->y);
            for (int a = 0; a < nt; ++a)
                if (s->rate[s->T[a]] <= 0) {
                    /* ascent only below rounding: at the maximum */
                    *certified = 1;
                    return delta;
                }
        }
        double dnew;
        double a = sph_envelope_max(c, INFINITY, &dnew);
        if (!(a > 0) || !isfinite(dnew) || !isfinite(a)) {
            /* no progress along an ascent direction: delta is maximal to rounding
             * (only if the direction was computed on every touching facet); a
             * capped unit-rate direction gets a second chance as the min-norm
             * one, whose zero certifies even on a subset */
            if (capped && ascent && !force_minnorm) {
                force_minnorm = 1;
                continue;
            }
            *certified = !(a > 0) && !capped;
            break;
        }
        force_minnorm = 0;
        sph_axpy(x, a, s->y, c->n);
        double old = delta;
        delta = sph_distances(c, x);
        /* interior and no longer growing fast (or growing without end: an
         * unbounded polytope): good enough to start */
        if (delta > 0 && ((old > 0 && delta < 1.5 * old) || s->unbounded)) break;
    }
    return delta;
}

/* ------------------------------------------------------------ centering */

/* the objective, O(n) for a diagonal H */
static double zval(const sph_ctx *c, const double *x)
{
    if (!c->hd) return tlbf_qp_objective(c->p, x);
    double z = 0.0;
    for (int j = 0; j < c->n; ++j)
        z += (0.5 * c->hd[j] * x[j] + (c->p->f ? c->p->f[j] : 0.0)) * x[j];
    return z;
}

/* line search maximizing delta along unit y on [0, amax]; moves x. The
 * distances are taken at x here: LSCPD's second direction once used those of
 * the point before its first move, stepped past the boundary (delta -0.05) and
 * the polish started outside K (docs/fuzzing.md) */
static int center_along(const sph_ctx *c, double *x, const double *y, double amax)
{
    qp_sphere *s = c->s;
    sph_distances(c, x);
    sph_rates(c, y);
    double sig = sph_step_to_boundary(c);
    if (sig < amax) amax = sig;
    if (!(amax > 0)) return 0;
    double dnew;
    double a = sph_envelope_max(c, amax, &dnew);
    if (!(a > 0) || !isfinite(a)) return 0;
    sph_axpy(x, a, y, c->n);
    (void)s;
    return 1;
}

static void centering(const sph_ctx *c, double *x, double scale, double zrise, int *cursor)
{
    qp_sphere *s = c->s;
    const int n = c->n;
    /* LSFN: facet normals that leave every touching facet (64) and descend (65) */
    for (int round = 0; round < 3; ++round) {
        double delta = sph_distances(c, x);
        int nt = sph_touching(c, delta, scale);
        sph_grad(c, x, s->gz);
        int found = -1;
        for (int t = 0; t < s->nfl && found < 0; ++t) {
            int j = s->fl[(*cursor + t) % s->nfl];
            if (-sph_fdot_fast(c, j, s->gz) / s->nrm[j] <= 0) /* (65) */
                continue;
            int ok = 1;
            for (int a = 0; a < nt && ok; ++a) /* (64) */
                if (s->T[a] != j && sph_ndot(c, s->T[a], j) <= 0) ok = 0;
            if (ok) found = t;
        }
        if (found < 0) break;
        int jf = s->fl[(*cursor + found) % s->nfl];
        *cursor = (*cursor + found + 1) % s->nfl;
        sph_unit_normal(c, jf, s->y);
        double hy = sph_yhy(c, s->y);
        double adesc = -sph_dot(s->gz, s->y, n) / hy; /* stop where (65) fails */
        if (!center_along(c, x, s->y, adesc)) break;
    }
    /* LSCPD: directions (66) and (67) */
    double zprev = zval(c, x);
    for (int rep = 0; rep < 3; ++rep) {
        double delta = sph_distances(c, x);
        int nt = sph_touching(c, delta, scale);
        sph_grad(c, x, s->gz);
        if (sph_nrm2(s->gz, n) <= 1e-300) break;
        int k = sph_build_gram(c, nt, s->gz, 1);
        for (int a = 0; a < k; ++a) {
            s->rhs1[a] = a < nt ? 1.0 : 0.0;
            s->rhs2[a] = a < nt ? 0.0 : 1.0;
        }
        if (sph_gram_solve(s, k, s->rhs1) || sph_gram_solve(s, k, s->rhs2)) break;
        /* y1: raise the touching facets on the (first-order) level set; accept
         * a rise of z up to zrise [ASM] */
        if (nt > 0) {
            sph_combine(c, nt, s->rhs1, s->gz, 1, s->y);
            double yn = sph_nrm2(s->y, n);
            if (yn > 1e-300) {
                for (int j = 0; j < n; ++j)
                    s->y[j] /= yn;
                double hy = sph_yhy(c, s->y), g1 = sph_dot(s->gz, s->y, n);
                /* z(x + a y) - z(x) = a g1 + a^2 hy / 2 <= zrise */
                double amax = (-g1 + sqrt(g1 * g1 + 2.0 * hy * zrise)) / hy;
                center_along(c, x, s->y, amax);
                sph_grad(c, x, s->gz);
            }
        }
        /* y2: descend while keeping the touching facets' distances */
        sph_combine(c, nt, s->rhs2, s->gz, 1, s->y);
        double yn = sph_nrm2(s->y, n);
        if (yn > 1e-300) {
            for (int j = 0; j < n; ++j)
                s->y[j] /= yn;
            double gy = sph_dot(s->gz, s->y, n);
            if (gy < 0) {
                double adesc = -gy / sph_yhy(c, s->y);
                center_along(c, x, s->y, adesc);
            }
        }
        double z = zval(c, x);
        if (zprev - z <= 1e-9 * fmax(1e-12, fabs(z))) break;
        zprev = z;
    }
}

/* ------------------------------------------------------------ descent */

/* try the ray from x0 along y (not normalized); keep it in best if better */
static void try_ray(const sph_ctx *c, const double *x0, double *y, const double *g0, int quad,
                    double pb, int fresh, double *zbest)
{
    qp_sphere *s = c->s;
    const int n = c->n;
    /* a direction that cancels to rounding noise (e.g. the gradient normal to
     * the facet it is projected on) carries no information: skip it; others
     * are re-projected on null(Aeq) so rounding cannot leave the affine set */
    if (!(sph_nrm2(y, n) > 1e-9 * sph_nrm2(g0, n))) return;
    sph_project(c, y);
    double yn = sph_nrm2(y, n);
    if (!(yn > 1e-300)) return;
    for (int j = 0; j < n; ++j)
        y[j] /= yn;
    double gy = sph_dot(g0, y, n);
    if (!(gy < 0)) return;
    if (!fresh) /* s->dist must be the distances of x0 */
        sph_distances(c, x0);
    sph_rates(c, y);
    double sig = sph_step_to_boundary(c), step;
    double amin = -gy / sph_yhy(c, y);
    if (quad && amin < sig)
        step = amin;
    else
        step = (1.0 - pb) * sig; /* pull back inside */
    if (!(step > 0) || !isfinite(step)) return;
    for (int j = 0; j < n; ++j)
        s->c[j] = x0[j] + step * y[j];
    double z = zval(c, s->c);
    if (z < *zbest) {
        *zbest = z;
        memcpy(s->best, s->c, sizeof(double) * (size_t)n);
    }
}

/* ------------------------------------------------------------ the solver */

/* one solve's settings and outputs */
typedef struct run {
    sph_ctx c;
    tlbf_qp_workspace *w;
    tlbf_qp_solution *sol;
    tlbf_error *err;
    int literal, quad, maxit;
    double pb, tol, scale;
} run;

/* finish with a status, x and a cause; returns 1 (the solve is done) */
static int finish(run *r, tlbf_qp_status status, const double *x, int code, const char *why)
{
    if (x) memcpy(r->sol->x, x, sizeof(double) * (size_t)r->c.n);
    r->sol->status = status;
    if (why) tlbf_error_set(r->err, code, "%s", why);
    return 1;
}

/* Aeq^T Pi = Q R: rows jpvt[0..re) of Aeq give R^T (Q^T x) = beq_piv; x_ln is
 * their least-norm solution (rows normalized by s->slab) */
static void least_norm(run *r, int re)
{
    qp_sphere *s = r->c.s;
    const tlbf_qp_problem *p = r->c.p;
    const int n = r->c.n, me = p->m_eq;
    for (int a = 0; a < re; ++a) {
        double v = p->beq[s->jpvt[a] - 1] * s->slab[s->jpvt[a] - 1];
        for (int b = 0; b < a; ++b)
            v -= s->Rq[b + (size_t)a * me] * s->cw[b];
        s->cw[a] = v / s->Rq[a + (size_t)a * me];
    }
    for (int a = 0; a < re; ++a)
        sph_axpy(s->xln, s->cw[a], s->Q + (size_t)a * n, n);
}

/* the affine set: pivoted QR of Aeq^T, least-norm solution x_ln; the literal
 * variant's slab half-widths. Returns 1 when the solve is finished. */
static int affine_set(run *r)
{
    qp_sphere *s = r->c.s;
    const tlbf_qp_problem *p = r->c.p;
    const int n = r->c.n, me = p->m_eq;
    memset(s->xln, 0, sizeof(double) * (size_t)n);
    s->re_qr = 0;
    if (me == 0) return 0;
    /* rows of Aeq normalized (range(Aeq^T) is unchanged; R is then well
     * conditioned for badly scaled rows); beq scaled alike in s->slab */
    for (int k = 0; k < me; ++k) {
        double rn = 0.0;
        for (int j = 0; j < n; ++j)
            rn += p->Aeq[k + (size_t)j * p->ldaeq] * p->Aeq[k + (size_t)j * p->ldaeq];
        rn = rn > 0 ? 1.0 / sqrt(rn) : 1.0;
        s->slab[k] = rn;
        for (int j = 0; j < n; ++j)
            s->Q[j + (size_t)k * n] = p->Aeq[k + (size_t)j * p->ldaeq] * rn;
    }
    memset(s->jpvt, 0, sizeof(int) * (size_t)me);
    int info = LAPACKE_dgeqp3_work(LAPACK_COL_MAJOR, n, me, s->Q, n, s->jpvt, s->tau, s->lwork,
                                   s->lwork_n);
    if (info != 0)
        return finish(r, TLBF_QP_NUMERICAL, NULL, TLBF_ENUMERIC,
                      "the pivoted QR of Aeq^T failed (LAPACK dgeqp3)");
    int kmax = me < n ? me : n;
    double r00 = fabs(s->Q[0]);
    int re = 0;
    while (re < kmax && fabs(s->Q[re + (size_t)re * n]) > 1e-10 * r00 && r00 > 0)
        ++re;
    for (int a = 0; a < re; ++a)
        for (int b = 0; b < re; ++b)
            s->Rq[a + (size_t)b * me] = a <= b ? s->Q[a + (size_t)b * n] : 0.0;
    if (re > 0 &&
        LAPACKE_dorgqr_work(LAPACK_COL_MAJOR, n, re, re, s->Q, n, s->tau, s->lwork, s->lwork_n) !=
            0)
        return finish(r, TLBF_QP_NUMERICAL, NULL, TLBF_ENUMERIC,
                      "forming the basis of range(Aeq^T) failed (LAPACK dorgqr)");
    r->c.re = re;
    s->re_qr = re;
    least_norm(r, re);
    /* consistency of the equalities at x_ln (the dispatch removed dependent
     * rows; this catches rows dependent only to within 1e-10) */
    for (int k = 0; k < me; ++k) {
        double res = -p->beq[k];
        for (int j = 0; j < n; ++j)
            res += p->Aeq[k + (size_t)j * p->ldaeq] * s->xln[j];
        if (fabs(res) > 1e-9 * fmax(1.0, fabs(p->beq[k]))) {
            tlbf_error_set(r->err, TLBF_EINFEASIBLE,
                           "equality row %d cannot be met with the others (residual %.3g at "
                           "their least-norm point)",
                           k, res);
            return finish(r, TLBF_QP_INFEASIBLE, s->xln, 0, NULL);
        }
    }
    if (r->literal) {
        r->c.re = 0;
        for (int k = 0; k < me; ++k) {
            double rn = 0.0;
            for (int j = 0; j < n; ++j)
                rn += p->Aeq[k + (size_t)j * p->ldaeq] * p->Aeq[k + (size_t)j * p->ldaeq];
            s->slab[k] = r->w->opt.slab_eps * sqrt(rn);
        }
    }
    return 0;
}

/* the chapter's trivial check: the minimizer over the affine set (literal:
 * the unconstrained minimum inside K, slabs included). 1 when it is the answer. */
static int trivial_check(run *r, double *x)
{
    qp_sphere *s = r->c.s;
    const tlbf_qp_problem *p = r->c.p;
    tlbf_qp_solution *sol = r->sol;
    const int n = r->c.n, mall = r->c.mall;
    qp_eqp *e = &r->w->eqp;
    memset(s->W, 0, sizeof(int) * (size_t)mall);
    if (!r->literal) {
        if (qp_eqp_solve(e, p, s->W, sol->x, sol) == 0 &&
            qp_primal_violation(p, sol->x) <= r->w->opt.feas_tol) {
            sol->trivial = 1;
            sol->status = TLBF_QP_OPTIMAL;
            sol->raw_objective = tlbf_qp_objective(p, sol->x);
            return 1;
        }
        return 0;
    }
    for (int j = 0; j < n; ++j)
        x[j] = p->f ? -p->f[j] : 0.0;
    if (p->H && p->f) LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', n, 1, r->w->Lh, n, x, n);
    for (int i = 0; i < r->c.mf; ++i) {
        if (i < mall && !qp_con_exists(p, i)) continue;
        if (sph_f_dot(&r->c, i, x) < sph_f_h(&r->c, i)) return 0;
    }
    memcpy(sol->x, x, sizeof(double) * (size_t)n);
    sol->trivial = 1;
    sol->status = TLBF_QP_OPTIMAL;
    qp_multipliers_lsq(e, p, sol->x, s->W, sol);
    return 1;
}

/* the projector on null(Aeq) (exact variant), the facets in use, their
 * right-hand sides and in-subspace norms (63). 1 when the solve is finished
 * (a facet constant on the affine set and violated there). */
static int facets(run *r)
{
    sph_ctx *c = &r->c;
    qp_sphere *s = c->s;
    const tlbf_qp_problem *p = c->p;
    const int n = c->n, mall = c->mall;
    c->pexp = !r->literal && c->re > 0;
    r->scale = 1.0;
    s->nfl = 0;
    for (int i = 0; i < c->mf; ++i) {
        s->on[i] = i >= mall || qp_con_exists(p, i);
        if (!s->on[i]) continue;
        s->fhv[i] = sph_f_h(c, i);
        double sg, g, pg;
        int j = sph_bound_var(c, i, &sg);
        if (j >= 0) {
            g = 1.0;
            pg = 1.0;
            if (c->pexp) {
                /* ||P e_j||^2 = 1 - ||row j of Q1||^2 */
                double q2 = 0.0;
                for (int k = 0; k < c->re; ++k)
                    q2 += s->Q[j + (size_t)k * n] * s->Q[j + (size_t)k * n];
                pg = sqrt(fmax(1.0 - q2, 0.0));
                if (pg < 1e-2) {
                    /* the difference keeps only sqrt(rounding) = 1e-8: a
                     * variable the equalities fix came out at 2e-8, above the
                     * 1e-8 test below, its distances and rates 1e7 times
                     * rounding, and Phase-I stepped to 1e37. P e_j itself is
                     * exact to rounding */
                    memset(s->nj, 0, sizeof(double) * (size_t)n);
                    s->nj[j] = 1.0;
                    sph_project(c, s->nj);
                    pg = sph_nrm2(s->nj, n);
                }
            }
        } else {
            double *ng = (double *)sph_stored_normal(c, i);
            memset(ng, 0, sizeof(double) * (size_t)n);
            sph_f_axpy(c, i, 1.0, ng);
            g = sph_nrm2(ng, n);
            sph_project(c, ng);
            pg = sph_nrm2(ng, n);
            if (pg > 1e-8 * g)
                for (int k = 0; k < n; ++k)
                    ng[k] /= pg;
        }
        if (pg <= 1e-8 * g) {
            /* constant on the affine set (to 1e-8): feasible or not, then unused
             * (the polish still holds it exactly) */
            s->on[i] = 0;
            double miss = sph_f_dot(c, i, s->xln) - s->fhv[i];
            if (miss < -r->w->opt.feas_tol * fmax(1.0, fabs(s->fhv[i]))) {
                char what[64];
                qp_con_describe(p, i < mall ? i : 0, what, sizeof what);
                tlbf_error_set(r->err, TLBF_EINFEASIBLE,
                               "the %s is fixed by the equalities and violated by %.3g",
                               i < mall ? what : "slab", -miss);
                return finish(r, TLBF_QP_INFEASIBLE, s->xln, 0, NULL);
            }
            continue;
        }
        s->nrm[i] = pg;
        s->fl[s->nfl++] = i;
        if (i >= p->m_ineq) r->scale = fmax(r->scale, fabs(s->fhv[i]));
    }
    return 0;
}

/* H identity or diagonal and few rows: the dual Newton method applies */
static int boxdual_structure(const run *r)
{
    const tlbf_qp_problem *p = r->c.p;
    return (!p->H || r->c.hd) && p->m_eq + p->m_ineq > 0 && p->m_ineq <= 64;
}

/* max violation of the facets in use (slabs included) at x, relative to
 * max(1, |h_i|) like qp_primal_violation */
static double facet_violation(const sph_ctx *c, const double *x)
{
    double v = 0.0;
    for (int t = 0; t < c->s->nfl; ++t) {
        int i = c->s->fl[t];
        double h = c->s->fhv[i], sl = sph_f_dot(c, i, x) - h;
        if (sl < 0) v = fmax(v, -sl / fmax(1.0, fabs(h)));
    }
    return v;
}

/* Phase-I: an interior point into x. *interior = 1 (interior), -1 (feasible
 * without interior: polish directly). 1 when the solve is finished. */
static int find_interior(run *r, double *x, int *interior)
{
    sph_ctx *c = &r->c;
    qp_sphere *s = c->s;
    const tlbf_qp_problem *p = c->p;
    const int n = c->n;
    *interior = 0;
    if (r->w->opt.x0) {
        memcpy(x, r->w->opt.x0, sizeof(double) * (size_t)n);
        /* move onto the affine set: x = x_ln + P x0 */
        if (!r->literal) {
            sph_project(c, x);
            sph_axpy(x, 1.0, s->xln, n);
        }
        *interior = sph_distances(c, x) > 0;
        if (*interior) return 0;
    }
    for (int j = 0; j < n; ++j) {
        double l = p->lb ? p->lb[j] : -INFINITY, u = p->ub ? p->ub[j] : INFINITY;
        x[j] = isfinite(l) && isfinite(u) ? 0.5 * (l + u)
            : isfinite(l)                 ? l + 1.0
            : isfinite(u)                 ? u - 1.0
                                          : 0.0;
    }
    /* onto the affine set, x <- x_ln + (I - Q1 Q1^T) x (literal: the slab
     * centres, with the same QR basis) */
    if (p->m_eq > 0) {
        int save_lit = c->literal, save_re = c->re;
        c->literal = 0;
        c->re = s->re_qr;
        sph_project(c, x);
        sph_axpy(x, 1.0, s->xln, n);
        c->literal = save_lit;
        c->re = save_re;
    }
    int certified = 0;
    /* at most 300 climbs [ASM]: beyond that Phase-I zigzags, and the fallback below
     * is cheaper */
    double d1 =
        phase_one(c, &r->w->eqp, x, r->scale, 4 * n + 20 < 300 ? 4 * n + 20 : 300, &certified);
    if (d1 > 0) {
        *interior = 1;
        return 0;
    }
    /* judged in the constraints' own units (normalized distances blow up on
     * facets nearly constant on the affine set); the literal variant in its
     * slabs' */
    double viol = r->literal ? facet_violation(c, x) : qp_primal_violation(p, x);
    /* a maximal radius of zero to rounding (a fixed variable, thin slabs) is a
     * set without interior, not a proof of infeasibility: the verdict needs a
     * violation beyond 1e-6 as well */
    if (certified && (d1 >= -1e-12 * fmax(1.0, r->scale) || viol <= 1e-6)) certified = 0;
    if (!(viol <= r->w->opt.feas_tol) && (certified || !(viol <= 1e-6))) {
        /* infeasible when delta's maximum is negative (certified); a far
         * uncertified stop is a numerical failure, not a verdict */
        char why[160];
        if (certified)
            snprintf(why, sizeof why,
                     "Phase-I: the largest ball inside the constraints has "
                     "radius %.3g < 0 (violation %.3g at its centre)",
                     d1, viol);
        else
            snprintf(why, sizeof why,
                     "Phase-I stopped without an interior point or a proof "
                     "of infeasibility (violation %.3g)",
                     viol);
        if (certified || r->literal)
            return finish(r, certified ? TLBF_QP_INFEASIBLE : TLBF_QP_NUMERICAL, x,
                          certified ? TLBF_EINFEASIBLE : TLBF_ENUMERIC, why);
        /* exact variant: Phase-I zigzags on nearly flat polytopes; rather than
         * fail, hand the problem to the exact dual Newton method (it needs no
         * feasible start) when the structure allows, else to the reference
         * solver (docs/qp.md) */
        if (boxdual_structure(r)) {
            int it = 0;
            tlbf_qp_kkt kk;
            if (qp_boxdual_solve(&s->bd, p, c->hd, x, 200, r->sol, &it) == 0) {
                tlbf_qp_kkt_check(p, r->sol, &kk);
                if (tlbf_qp_kkt_max(&kk) <= 1e-9) {
                    r->sol->polish_iterations = it;
                    r->sol->polished = 1;
                    r->sol->status = TLBF_QP_OPTIMAL;
                    return 1;
                }
            }
        }
        qp_gi_solve(s->gfb, r->w->Lh, &r->w->opt, p, r->sol, r->err);
        r->sol->polish_iterations = r->sol->iterations;
        r->sol->iterations = 0;
        r->sol->polished = r->sol->status == TLBF_QP_OPTIMAL;
        return 1;
    }
    /* feasible without interior (e.g. lb == ub, degenerate columns), or an
     * uncertified stop close to feasibility: polish directly */
    *interior = -1;
    return 0;
}

/* One sphere iteration from x: centering to x_r, then the descent steps D1-D5.1;
 * x and *z become the best point found (or stay). */
static void one_iteration(run *r, double *x, double *z, double *last_drop, int *cursor,
                          int *have_prev)
{
    sph_ctx *c = &r->c;
    qp_sphere *s = c->s;
    const int n = c->n, quad = r->quad;
    const double pb = r->pb, z0 = *z;
    /* centering -> x_r; (66) may raise z a little [ASM]: at most 5% of the last
     * decrease and 1e-4 |z| */
    centering(c, x, r->scale, fmin(0.05 * *last_drop, 1e-4 * fabs(*z)), cursor);
    memcpy(s->xr, x, sizeof(double) * (size_t)n);
    double zbest = zval(c, s->xr);
    memcpy(s->best, s->xr, sizeof(double) * (size_t)n);
    double delta = sph_distances(c, s->xr);
    int nt = sph_touching(c, delta, r->scale);
    sph_grad(c, s->xr, s->gz);
    /* D1 */
    for (int j = 0; j < n; ++j)
        s->y[j] = -s->gz[j];
    try_ray(c, s->xr, s->y, s->gz, quad, pb, 1, &zbest);
    /* D2: path of centres */
    if (*have_prev) {
        for (int j = 0; j < n; ++j)
            s->y[j] = s->xr[j] - s->xr_prev[j];
        try_ray(c, s->xr, s->y, s->gz, quad, pb, 1, &zbest);
    }
    /* D3 (69) per touching facet, and D4 (70) their average in s->gn */
    memset(s->gn, 0, sizeof(double) * (size_t)n);
    for (int a = 0; a < nt; ++a) {
        int i = s->T[a];
        s->rhs1[a] = s->dist[i];
        sph_unit_normal(c, i, s->nj);
        double t = sph_dot(s->nj, s->gz, n);
        for (int j = 0; j < n; ++j) {
            s->y[j] = -s->gz[j] + t * s->nj[j];
            s->gn[j] += s->y[j] / nt;
        }
        try_ray(c, s->xr, s->y, s->gz, quad, pb, 1, &zbest);
    }
    if (nt > 1) {
        memcpy(s->y, s->gn, sizeof(double) * (size_t)n);
        try_ray(c, s->xr, s->y, s->gz, quad, pb, 1, &zbest);
    }
    /* D5.1: from the near touching points (71) */
    for (int a = 0; a < nt; ++a) {
        int i = s->T[a];
        double dist_i = s->rhs1[a];
        sph_unit_normal(c, i, s->nj);
        for (int j = 0; j < n; ++j)
            s->ntp[j] = s->xr[j] - (1.0 - pb) * dist_i * s->nj[j];
        sph_grad(c, s->ntp, s->gn);
        double t = sph_dot(s->nj, s->gn, n);
        for (int j = 0; j < n; ++j)
            s->y[j] = -s->gn[j] + t * s->nj[j];
        try_ray(c, s->ntp, s->y, s->gn, quad, pb, 0, &zbest);
    }
    memcpy(s->xr_prev, s->xr, sizeof(double) * (size_t)n);
    *have_prev = 1;
    if (zbest <= z0) {
        memcpy(x, s->best, sizeof(double) * (size_t)n);
        *z = zbest;
    } else {
        /* no better point than the iterate we started from (s->c0): keep it */
        memcpy(x, s->c0, sizeof(double) * (size_t)n);
        *z = z0;
    }
    double drop = z0 - *z;
    if (drop > 0) *last_drop = drop;
}

/* the sphere iterations from the interior point x; returns their count */
static int sphere_iterations(run *r, double *x, double *z)
{
    int cursor = 0, have_prev = 0, iters = 0;
    double last_drop = fabs(*z) * 1e-2 + 1e-12;
    while (iters < r->maxit) {
        ++iters;
        double z0 = *z;
        memcpy(r->c.s->c0, x, sizeof(double) * (size_t)r->c.n);
        one_iteration(r, x, z, &last_drop, &cursor, &have_prev);
        if (z0 - *z <= r->tol * fmax(1e-12, fabs(*z))) break;
    }
    return iters;
}

/* the polish (docs/math.md §8.6, exact variant) from the sphere point x; else the
 * sphere point with least-squares multipliers */
static void polish(run *r, const double *x, int interior)
{
    sph_ctx *c = &r->c;
    qp_sphere *s = c->s;
    const tlbf_qp_problem *p = c->p;
    tlbf_qp_solution *sol = r->sol;
    const int n = c->n, mall = c->mall;
    qp_eqp *e = &r->w->eqp;
    sph_distances(c, x);
    /* active-set guess [ASM]: facets within 1e-2 (scaled) of the sphere point;
     * on the benchmark 1e-2..3e-2 need the fewest polish iterations */
    double act = 1e-2 * fmax(1.0, r->scale);
    for (int i = 0; i < mall; ++i)
        s->W[i] = s->on[i] && s->dist[i] <= act;
    if (!r->literal && r->w->opt.polish) {
        int pit = 0, maxit = 4 * (n + p->m_ineq) + 20, rc;
        tlbf_qp_kkt kk;
        if (boxdual_structure(r)) {
            /* the effort QP's structure (diagonal H, few rows): the exact dual
             * Newton polish, O(n m^2) per iteration; the primal active set
             * below if it stalls */
            rc = qp_boxdual_solve(&s->bd, p, c->hd, x, 100, sol, &pit);
            sol->polish_iterations = pit;
            if (rc == 0) {
                tlbf_qp_kkt_check(p, sol, &kk);
                if (tlbf_qp_kkt_max(&kk) <= 1e-9) {
                    sol->polished = 1;
                    sol->status = TLBF_QP_OPTIMAL;
                    return;
                }
            }
        }
        memcpy(s->c, x, sizeof(double) * (size_t)n);
        rc = qp_primal_active_set(e, p, s->c, s->W, maxit, r->w->opt.feas_tol, sol, &pit);
        sol->polish_iterations += pit;
        if (rc == 0) {
            /* the polish must pass the certificate itself */
            tlbf_qp_kkt_check(p, sol, &kk);
            if (!(tlbf_qp_kkt_max(&kk) <= 1e-9)) rc = TLBF_ETOLERANCE;
        }
        if (rc != 0) {
            /* a bad guess (cycling on a degenerate set, or an inaccurate answer on
             * a badly scaled one): once more from the sphere point with no guess,
             * adding one blocking constraint at a time */
            int pit2 = 0;
            memcpy(s->c, x, sizeof(double) * (size_t)n);
            memset(s->W, 0, sizeof(int) * (size_t)mall);
            rc = qp_primal_active_set(e, p, s->c, s->W, maxit, r->w->opt.feas_tol, sol, &pit2);
            sol->polish_iterations += pit2;
            if (rc == 0) {
                /* held to the certificate like the first try: from a start
                 * outside K the primal method ends outside it too */
                tlbf_qp_kkt_check(p, sol, &kk);
                if (!(tlbf_qp_kkt_max(&kk) <= 1e-9)) rc = TLBF_ETOLERANCE;
            }
        }
        if (rc == 0) {
            sol->polished = 1;
            sol->status = TLBF_QP_OPTIMAL;
            return;
        }
        /* polish failed: back to the sphere point, which is only an answer if
         * the sphere iterations ran and it is feasible */
        memcpy(sol->x, x, sizeof(double) * (size_t)n);
        for (int i = 0; i < mall; ++i)
            s->W[i] = s->on[i] && s->dist[i] <= act;
        tlbf_error_set(r->err, TLBF_ENUMERIC,
                       "the active-set polish failed (%s after %d iterations)",
                       rc == TLBF_EMAXITER         ? "iteration limit"
                           : rc == TLBF_ETOLERANCE ? "an answer that fails the certificate"
                                                   : "singular or inconsistent working set",
                       sol->polish_iterations);
        if (interior < 0 || qp_primal_violation(p, x) > r->w->opt.feas_tol) {
            /* no feasible point in hand: an infeasible problem ends here when
             * Phase-I stopped just short of feasibility, so let the reference
             * method (it needs no feasible start and proves infeasibility)
             * give the verdict rather than call it a numerical failure */
            qp_gi_solve(s->gfb, r->w->Lh, &r->w->opt, p, sol, r->err);
            sol->polish_iterations += sol->iterations;
            sol->iterations = 0;
            sol->polished = sol->status == TLBF_QP_OPTIMAL;
            if (sol->status == TLBF_QP_OPTIMAL || sol->status == TLBF_QP_INFEASIBLE) return;
            sol->status = TLBF_QP_NUMERICAL;
        } else
            sol->status = TLBF_QP_MAXITER;
    }
    if (qp_multipliers_lsq(e, p, sol->x, s->W, sol) != 0) {
        sol->status = TLBF_QP_NUMERICAL;
        tlbf_error_set(r->err, TLBF_ENUMERIC,
                       "least-squares multipliers failed (LAPACK dgelsd did not converge)");
    }
    memcpy(sol->working_set, s->W, sizeof(int) * (size_t)mall);
}

int qp_sphere_solve(tlbf_qp_workspace *w, const tlbf_qp_problem *p, tlbf_qp_solution *sol,
                    int literal, tlbf_error *err)
{
    qp_sphere *s = w->sphere;
    const int n = p->n, me = p->m_eq, mall = qp_mall(p);
    run r = {.c = {.p = p,
                   .s = s,
                   .n = n,
                   .mall = mall,
                   .mf = mall + (literal ? 2 * me : 0),
                   .re = 0,
                   .literal = literal,
                   .pexp = 0,
                   .feas_tol = w->opt.feas_tol,
                   .hd = w->h_diag ? w->hdiag : NULL},
             .w = w,
             .sol = sol,
             .err = err,
             .literal = literal,
             .quad = literal ? 0 : w->opt.quadratic_step,
             .pb = w->opt.pullback_eps,
             .tol = w->opt.tol > 0 ? w->opt.tol : (literal ? 1e-9 : 1e-6),
             .maxit = w->opt.max_iter > 0 ? w->opt.max_iter
                                          : (literal ? 200 : TLBF_QP_SPHERE_DEFAULT_ITERATIONS)};
    double *x = s->x;
    int interior = 0;
    if (affine_set(&r) || trivial_check(&r, x) || facets(&r) || find_interior(&r, x, &interior))
        return 0;
    int iters = 0;
    double z = zval(&r.c, x);
    if (interior > 0) iters = sphere_iterations(&r, x, &z);
    sol->iterations = iters;
    sol->raw_objective = z;
    sol->status = iters >= r.maxit ? TLBF_QP_MAXITER : TLBF_QP_OPTIMAL;
    if (sol->status == TLBF_QP_MAXITER)
        tlbf_error_set(err, TLBF_EMAXITER, "the sphere iterations did not converge in %d", iters);
    memcpy(sol->x, x, sizeof(double) * (size_t)n);
    polish(&r, x, interior);
    return 0;
}
