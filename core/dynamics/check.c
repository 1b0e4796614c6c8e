/* check.c - the dynamics self-check of a compiled system (tlbf_dynamics.h).
 * Random numbers: GSL's Mersenne twister, seeded by the caller. The KKT
 * system is solved with LAPACKE_dgesv; everything else is the system's own
 * queries. */
#include "tlbf_dynamics.h"

#include <gsl/gsl_rng.h>
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Samples of the drift simulation (every duration / 200 s, tlbf_dynamics.h):
 * enough to see an oscillating energy error, few enough to cost nothing. */
#define CHECK_DRIFT_SAMPLES 200

void tlbf_check_defaults(tlbf_check_options *opt)
{
    memset(opt, 0, sizeof *opt); /* the limits: zero = the defaults */
    opt->samples = 10;
    opt->seed = 1;
    opt->duration = 1.0;
    opt->accuracy = 1e-8;
    opt->constraint_tolerance = 1e-10;
    opt->fd_step = 1e-6;
    opt->tol_kkt = 1e-10;
    opt->tol_jacobian = 1e-6;
    opt->tol_energy = 1e-5;
    opt->tol_constraint = 1e-8;
}

static double inf_norm(const double *v, int n)
{
    double m = 0;
    for (int i = 0; i < n; ++i) {
        if (isnan(v[i])) return NAN;
        m = fmax(m, fabs(v[i]));
    }
    return m;
}

static double max_diff(const double *a, const double *b, int n)
{
    double m = 0;
    for (int i = 0; i < n; ++i) {
        double d = fabs(a[i] - b[i]);
        if (d > m || isnan(d)) m = isnan(d) ? INFINITY : d;
    }
    return m;
}

static double now_seconds(void)
{
    struct timespec ts;
    timespec_get(&ts, TIME_UTC);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Range to sample a coordinate from. */
static void sample_range(const tlbf_coordinate_desc *c, double *lo, double *hi)
{
    *lo = c->range[0];
    *hi = c->range[1];
    if (!isfinite(*lo) || !isfinite(*hi) || !(*hi > *lo) || *hi - *lo > 1e3) {
        *lo = -1.0;
        *hi = 1.0;
    }
}

/* A random assembled state in st. */
static int random_state(const tlbf_system *sys, tlbf_state *st, gsl_rng *rng, double *q, double *u,
                        tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    int n = tlbf_system_n(sys);
    for (int i = 0; i < n; ++i) {
        double lo, hi;
        sample_range(&d->coords[tlbf_system_coordinate_desc(sys, i)], &lo, &hi);
        q[i] = lo + (hi - lo) * gsl_rng_uniform(rng);
        u[i] = 2.0 * gsl_rng_uniform(rng) - 1.0;
    }
    int rc = tlbf_state_set_q(sys, st, q, err);
    if (!rc) rc = tlbf_state_set_u(sys, st, u, err);
    if (!rc) rc = tlbf_state_assemble(sys, st, err);
    return rc;
}

typedef struct work {
    double *q, *u, *q0, *tau, *M, *b, *g, *Phi, *bias, *A, *rhs, *udot, *lambda;
    double *J, *pp, *pm, *phip, *phim;
    int *ipiv, *bodies;
    int nbodies;
} work;

static void work_free(work *w)
{
    free(w->q), free(w->u), free(w->q0), free(w->tau), free(w->M), free(w->b), free(w->g);
    free(w->Phi), free(w->bias), free(w->A), free(w->rhs), free(w->udot), free(w->lambda);
    free(w->J), free(w->pp), free(w->pm), free(w->phip), free(w->phim), free(w->ipiv);
    free(w->bodies);
}

static int work_alloc(const tlbf_system *sys, work *w)
{
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    size_t n = (size_t)tlbf_system_n(sys), nc = (size_t)tlbf_system_nc(sys), N = n + nc;
    size_t nb = (size_t)d->n_bodies;
    memset(w, 0, sizeof *w);
    w->q = calloc(n + 1, sizeof(double));
    w->u = calloc(n + 1, sizeof(double));
    w->q0 = calloc(n + 1, sizeof(double));
    w->tau = calloc(n + 1, sizeof(double));
    w->M = calloc(n * n + 1, sizeof(double));
    w->b = calloc(n + 1, sizeof(double));
    w->g = calloc(n + 1, sizeof(double));
    w->Phi = calloc(nc * n + 1, sizeof(double));
    w->bias = calloc(nc + 1, sizeof(double));
    w->A = calloc(N * N + 1, sizeof(double));
    w->rhs = calloc(N + 1, sizeof(double));
    w->udot = calloc(n + 1, sizeof(double));
    w->lambda = calloc(nc + 1, sizeof(double));
    w->J = calloc(3 * n * nb + 1, sizeof(double));
    w->pp = calloc(3 * nb + 1, sizeof(double));
    w->pm = calloc(3 * nb + 1, sizeof(double));
    w->phip = calloc(nc + 1, sizeof(double));
    w->phim = calloc(nc + 1, sizeof(double));
    w->ipiv = calloc(N + 1, sizeof(int));
    w->bodies = calloc(nb + 1, sizeof(int));
    if (!w->q || !w->u || !w->q0 || !w->tau || !w->M || !w->b || !w->g || !w->Phi || !w->bias ||
        !w->A || !w->rhs || !w->udot || !w->lambda || !w->J || !w->pp || !w->pm || !w->phip ||
        !w->phim || !w->ipiv || !w->bodies)
        return TLBF_ENOMEM;
    for (int bi = 1; bi < d->n_bodies; ++bi) /* kinematic-only bodies included */
        w->bodies[w->nbodies++] = bi;
    return 0;
}

/* 1: KKT solve against Simbody's forward dynamics at the current state. */
static int check_kkt(const tlbf_system *sys, tlbf_state *st, work *w, gsl_rng *rng,
                     double *res_backward, double *res_udot, double *res_lambda, tlbf_error *err)
{
    int n = tlbf_system_n(sys), nc = tlbf_system_nc(sys), N = n + nc;
    int rc = tlbf_mass_matrix(sys, st, w->M, err);
    if (!rc) rc = tlbf_coriolis(sys, st, w->b, err);
    if (!rc) rc = tlbf_gravity(sys, st, w->g, err);
    if (!rc && nc) rc = tlbf_constraint_jacobian(sys, st, w->Phi, err);
    if (!rc && nc) rc = tlbf_constraint_bias(sys, st, w->bias, err);
    if (rc) return rc;
    double scale = fmax(1.0, inf_norm(w->g, n));
    for (int i = 0; i < n; ++i)
        w->tau[i] = scale * (2.0 * gsl_rng_uniform(rng) - 1.0);
    rc = tlbf_forward_dynamics(sys, st, w->tau, w->udot, w->lambda, err);
    if (rc) return rc;
    memset(w->A, 0, (size_t)N * N * sizeof *w->A);
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
            w->A[i + (size_t)j * N] = w->M[i + (size_t)j * n];
    for (int r = 0; r < nc; ++r)
        for (int j = 0; j < n; ++j) {
            double p = w->Phi[r + (size_t)j * nc];
            w->A[(n + r) + (size_t)j * N] = p;  /* Phi in the lower-left block */
            w->A[j + (size_t)(n + r) * N] = -p; /* -Phi^T in the upper-right block */
        }
    for (int i = 0; i < n; ++i)
        w->rhs[i] = w->tau[i] - w->b[i] - w->g[i];
    for (int r = 0; r < nc; ++r)
        w->rhs[n + r] = -w->bias[r];
    /* Backward error first (A and rhs are overwritten by dgesv): do Simbody's
     * udot and lambda satisfy the equations built from the bridge's M, b, g,
     * Phi, Phidot u? Normwise relative residual
     *   |A x_sb - rhs|_inf / (|A|_inf |x_sb|_inf + |rhs|_inf),
     * independent of the conditioning of A (phantom bodies of 1e-4 kg make
     * it large), unlike the forward error below. */
    {
        double rmax = 0, anorm = 0, xnorm = 0, bnorm = 0;
        for (int i = 0; i < N; ++i) {
            double xi = i < n ? w->udot[i] : w->lambda[i - n];
            xnorm = fmax(xnorm, fabs(xi));
            bnorm = fmax(bnorm, fabs(w->rhs[i]));
            double ri = -w->rhs[i], rowsum = 0;
            for (int j = 0; j < N; ++j) {
                double a = w->A[i + (size_t)j * N];
                double xj = j < n ? w->udot[j] : w->lambda[j - n];
                ri += a * xj;
                rowsum += fabs(a);
            }
            anorm = fmax(anorm, rowsum);
            rmax = fmax(rmax, fabs(ri));
        }
        *res_backward = rmax / fmax(anorm * xnorm + bnorm, 1e-300);
    }
    lapack_int info = LAPACKE_dgesv(LAPACK_COL_MAJOR, N, 1, w->A, N, w->ipiv, w->rhs, N);
    if (info != 0)
        return tlbf_error_set(err, TLBF_ERANK,
                              "check: the KKT matrix [M -Phi^T; Phi 0] is singular (dgesv info "
                              "%d): constraints dependent or a massless mobility",
                              (int)info);
    *res_udot = max_diff(w->rhs, w->udot, n) / fmax(inf_norm(w->udot, n), 1e-12);
    *res_lambda =
        nc ? max_diff(w->rhs + n, w->lambda, nc) / fmax(inf_norm(w->lambda, nc), 1e-12) : 0.0;
    return 0;
}

/* 2: central differences of the mass-centre stations and of phi. */
static int check_fd(const tlbf_system *sys, tlbf_state *st, work *w, double h, double *station_err,
                    double *phi_err, int *skipped, tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    int n = tlbf_system_n(sys), nc = tlbf_system_nc(sys), nb = w->nbodies;
    int rc = 0;
    double jmax = 0, pmax = 0;
    for (int k = 0; k < nb && !rc; ++k) {
        rc = tlbf_station_jacobian(sys, st, w->bodies[k], d->bodies[w->bodies[k]].mass_center,
                                   w->J + (size_t)3 * n * k, NULL, err);
        jmax = fmax(jmax, inf_norm(w->J + (size_t)3 * n * k, 3 * n));
    }
    if (!rc && nc) {
        rc = tlbf_constraint_jacobian(sys, st, w->Phi, err);
        pmax = inf_norm(w->Phi, nc * n);
    }
    if (rc) return rc;
    tlbf_state_get_q(sys, st, w->q0);
    *skipped = 0;
    double es = 0, ep = 0;
    for (int i = 0; i < n && !rc; ++i) {
        int di = tlbf_system_coordinate_desc(sys, i);
        const tlbf_joint_desc *j = &d->joints[d->coords[di].joint];
        int skip = j->type == TLBF_JOINT_BALL;
        if (j->type == TLBF_JOINT_FREE)
            for (int c = 0; c < 3; ++c)
                skip |= j->coords[c] == di;
        if (skip) {
            ++*skipped;
            continue;
        }
        for (int sgn = 0; sgn < 2 && !rc; ++sgn) {
            memcpy(w->q, w->q0, (size_t)n * sizeof *w->q);
            w->q[i] += sgn ? -h : h;
            rc = tlbf_state_set_q(sys, st, w->q, err);
            double *p = sgn ? w->pm : w->pp;
            for (int k = 0; k < nb && !rc; ++k)
                rc = tlbf_station_position(sys, st, w->bodies[k],
                                           d->bodies[w->bodies[k]].mass_center, p + 3 * k, err);
            if (!rc && nc) rc = tlbf_constraint_errors(sys, st, sgn ? w->phim : w->phip, err);
        }
        if (rc) break;
        for (int k = 0; k < nb; ++k)
            for (int c = 0; c < 3; ++c) {
                double fd = (w->pp[3 * k + c] - w->pm[3 * k + c]) / (2 * h);
                double an = w->J[(size_t)3 * n * k + c + 3 * (size_t)i];
                es = fmax(es, fabs(fd - an));
            }
        for (int r = 0; r < nc; ++r) {
            double fd = (w->phip[r] - w->phim[r]) / (2 * h);
            ep = fmax(ep, fabs(fd - w->Phi[r + (size_t)nc * i]));
        }
    }
    int rc2 = tlbf_state_set_q(sys, st, w->q0, err);
    if (!rc) rc = rc2;
    *station_err = es / fmax(1.0, jmax);
    *phi_err = ep / fmax(1.0, pmax);
    return rc;
}

/* 3: unactuated simulation: energy and constraint drift. */
static int check_sim(const tlbf_system *sys, tlbf_state *st0, const tlbf_check_options *opt,
                     tlbf_check_result *res, tlbf_error *err)
{
    int nc = tlbf_system_nc(sys);
    tlbf_state *st = NULL;
    tlbf_integrator *it = NULL;
    double *phi = calloc((size_t)nc + 1, sizeof *phi);
    if (!phi) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    int rc = tlbf_state_clone(sys, st0, &st, err);
    tlbf_sb_integrator_options io = {opt->accuracy, opt->constraint_tolerance, 0.0};
    if (!rc) rc = tlbf_integrator_create(sys, st, &io, NULL, NULL, &it, err);
    if (!rc)
        rc = tlbf_integrator_set_limits(it, &opt->limits, "check: energy drift simulation",
                                        opt->duration, err);
    double ke = 0, pe = 0, e0 = 0, kemax = 0, dmax = 0, cmax = 0;
    if (!rc) rc = tlbf_energy(sys, st, &ke, &pe, err);
    e0 = ke + pe;
    kemax = fabs(ke);
    if (!rc && nc) {
        rc = tlbf_constraint_errors(sys, st, phi, err);
        cmax = inf_norm(phi, nc);
    }
    const int steps = CHECK_DRIFT_SAMPLES;
    double t0 = now_seconds();
    for (int k = 1; k <= steps && !rc; ++k) {
        rc = tlbf_integrator_step_to(it, opt->duration * k / steps, err);
        if (!rc) rc = tlbf_energy(sys, st, &ke, &pe, err);
        if (!rc && nc) rc = tlbf_constraint_errors(sys, st, phi, err);
        if (rc) break;
        kemax = fmax(kemax, fabs(ke));
        dmax = fmax(dmax, fabs(ke + pe - e0));
        if (nc) cmax = fmax(cmax, inf_norm(phi, nc));
    }
    res->sim_seconds = now_seconds() - t0;
    if (!rc) {
        long st_steps = 0, evals = 0;
        tlbf_integrator_stats(it, &st_steps, &evals);
        res->sim_steps = st_steps;
        res->sim_duration = opt->duration;
        res->energy_initial = e0;
        res->kinetic_max = kemax;
        res->energy_drift_rel = res->conservative ? dmax / fmax(fmax(fabs(e0), kemax), 1e-12) : NAN;
        res->constraint_drift_max = cmax;
    } else if (rc != TLBF_EMAXITER) {
        tlbf_error_prefix(err, "check: simulation: ");
    }
    tlbf_integrator_free(it);
    tlbf_state_free(st);
    free(phi);
    return rc;
}

int tlbf_check_run(const tlbf_system *sys, const tlbf_check_options *opt_in, tlbf_check_result *res,
                   tlbf_error *err)
{
    tlbf_check_options opt;
    if (opt_in)
        opt = *opt_in;
    else
        tlbf_check_defaults(&opt);
    memset(res, 0, sizeof *res);
    res->n = tlbf_system_n(sys);
    res->nc = tlbf_system_nc(sys);
    res->dof = res->n - res->nc;
    res->conservative = tlbf_system_is_conservative(sys);
    res->energy_drift_rel = NAN;
    res->constraint_drift_max = NAN;
    if (opt.samples < 1 || !(opt.fd_step > 0) || !(opt.accuracy > 0) || opt.duration < 0)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "check: need samples >= 1, fd_step > 0, accuracy > 0, duration >= 0");
    if (!(opt.duration <= TLBF_MAX_DURATION))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "check: duration %g s is outside the accepted range [0, %g] s "
                              "(docs/limits.md)",
                              opt.duration, TLBF_MAX_DURATION);
    if (res->n == 0)
        return tlbf_error_set(err, TLBF_EINVAL, "check: the system has no coordinates");

    work w;
    tlbf_state *st = NULL, *first = NULL;
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    int rc = work_alloc(sys, &w);
    if (rc || !rng) {
        work_free(&w);
        if (rng) gsl_rng_free(rng);
        return tlbf_error_set(err, TLBF_ENOMEM, "check: out of memory");
    }
    gsl_rng_set(rng, opt.seed);
    rc = tlbf_state_create(sys, &st, err);
    for (int s = 0; s < opt.samples && !rc; ++s) {
        double rb = 0, ru = 0, rl = 0, es = 0, ep = 0;
        int skipped = 0;
        rc = random_state(sys, st, rng, w.q, w.u, err);
        if (!rc && s == 0) rc = tlbf_state_clone(sys, st, &first, err);
        if (!rc) rc = check_kkt(sys, st, &w, rng, &rb, &ru, &rl, err);
        if (!rc) rc = check_fd(sys, st, &w, opt.fd_step, &es, &ep, &skipped, err);
        if (rc) break;
        res->kkt_residual_max = fmax(res->kkt_residual_max, rb);
        res->kkt_udot_max = fmax(res->kkt_udot_max, ru);
        res->kkt_lambda_max = fmax(res->kkt_lambda_max, rl);
        res->station_fd_error_max = fmax(res->station_fd_error_max, es);
        res->constraint_fd_error_max = fmax(res->constraint_fd_error_max, ep);
        res->fd_columns_skipped = skipped;
        res->samples = s + 1;
    }
    res->jacobian_fd_error_max = fmax(res->station_fd_error_max, res->constraint_fd_error_max);
    if (!rc && opt.duration > 0) rc = check_sim(sys, first, &opt, res, err);
    tlbf_state_free(first);
    tlbf_state_free(st);
    gsl_rng_free(rng);
    work_free(&w);
    if (rc) return rc;

    /* NaN never passes */
    res->pass_kkt = res->kkt_residual_max <= opt.tol_kkt;
    res->pass_jacobian = res->jacobian_fd_error_max <= opt.tol_jacobian;
    res->pass_energy = isnan(res->energy_drift_rel) && (!res->conservative || opt.duration == 0)
        ? 1
        : res->energy_drift_rel <= opt.tol_energy;
    res->pass_constraint = isnan(res->constraint_drift_max) && opt.duration == 0
        ? 1
        : res->constraint_drift_max <= opt.tol_constraint;
    res->passed = res->pass_kkt && res->pass_jacobian && res->pass_energy && res->pass_constraint;
    if (!res->passed) {
        char msg[TLBF_ERROR_MESSAGE_SIZE] = "";
        size_t len = 0;
#define FIG(ok, name, val, tol)                                                                    \
    if (!(ok) && len < sizeof msg)                                                                 \
        len += (size_t)snprintf(msg + len, sizeof msg - len, "%s%s %.3g > tolerance %.3g",         \
                                len ? "; " : "", name, val, tol);
        FIG(res->pass_kkt, "kkt_residual_max", res->kkt_residual_max, opt.tol_kkt)
        FIG(res->pass_jacobian, "jacobian_fd_error_max", res->jacobian_fd_error_max,
            opt.tol_jacobian)
        FIG(res->pass_energy, "energy_drift_rel", res->energy_drift_rel, opt.tol_energy)
        FIG(res->pass_constraint, "constraint_drift_max", res->constraint_drift_max,
            opt.tol_constraint)
#undef FIG
        return tlbf_error_set(err, TLBF_ETOLERANCE, "check failed: %s", msg);
    }
    return 0;
}
