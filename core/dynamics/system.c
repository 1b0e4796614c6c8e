/* system.c - the compiled system's accessors, its states and the integrator
 * with its run limits (tlbf_dynamics.h). Compilation is in system_build.c,
 * the queries in system_query.c, the frame helpers in system_geometry.c;
 * docs/system.md describes all four.
 *
 * A state permutes between the system order (unlocked coordinates in
 * description order) and the bridge's q order through per-state scratch
 * sized at creation: no allocation per query. */
#define _POSIX_C_SOURCE 200809L
#include "system_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* ----------------------------------------------------------------- accessors */

const tlbf_model_desc *tlbf_system_desc(const tlbf_system *sys)
{
    return &sys->desc;
}
const tlbf_sb_model *tlbf_system_sb(const tlbf_system *sys)
{
    return sys->sb;
}
int tlbf_system_n(const tlbf_system *sys)
{
    return sys->n;
}
int tlbf_system_nc(const tlbf_system *sys)
{
    return sys->nc;
}
int tlbf_system_is_conservative(const tlbf_system *sys)
{
    return sys->conservative;
}
const tlbf_notes *tlbf_system_notes(const tlbf_system *sys)
{
    return &sys->notes;
}
int tlbf_system_n_kinematic_bodies(const tlbf_system *sys)
{
    return sys->n_kinematic;
}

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

int tlbf_sys_state_alloc(const tlbf_system *sys, tlbf_state **st, tlbf_error *err)
{
    tlbf_state *s = calloc(1, sizeof *s);
    size_t n = (size_t)sys->n, nc = (size_t)sys->nc, nd = (size_t)sys->desc.n_coords + 1;
    if (s) {
        s->qd = calloc(nd, sizeof(double));
        s->ud = calloc(nd, sizeof(double));
        /* matrix: the largest of M (n x n), Phi (nc x n) and a frame Jacobian (6 x n) */
        size_t rows = n > nc ? n : nc;
        rows = rows > 6 ? rows : 6;
        s->block = calloc(2 * n + rows * n + 1, sizeof(double));
        if (s->block) {
            s->scratch.vec_a = s->block;
            s->scratch.vec_b = s->block + n;
            s->scratch.matrix = s->block + 2 * n;
        }
        s->v = calloc(n + 1, sizeof(double));
        s->D = calloc((nd + 1) * (n + 1), sizeof(double));
        s->J6 = calloc(6 * n + 6, sizeof(double));
    }
    if (!s || !s->qd || !s->ud || !s->block || !s->v || !s->D || !s->J6) {
        if (s) {
            free(s->qd), free(s->ud), free(s->block), free(s->v), free(s->D), free(s->J6);
            free(s);
        }
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory allocating a state");
    }
    *st = s;
    return 0;
}

void tlbf_state_free(tlbf_state *st)
{
    if (!st) return;
    if (st->owns_sb) tlbf_sb_state_free(st->sb);
    free(st->qd);
    free(st->ud);
    free(st->block);
    free(st->v);
    free(st->D);
    free(st->J6);
    free(st);
}

int tlbf_state_create(const tlbf_system *sys, tlbf_state **st, tlbf_error *err)
{
    if (!sys || !st) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_state_create: NULL argument");
    *st = NULL;
    tlbf_state *s = NULL;
    int rc = tlbf_sys_state_alloc(sys, &s, err);
    if (rc) return rc;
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
    if (!rc) rc = tlbf_state_set_u(sys, s, q, err);
    if (!rc) rc = tlbf_state_assemble(sys, s, err);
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
    if (rc) return rc;
    if (dst->owns_sb) tlbf_sb_state_free(dst->sb);
    dst->sb = copy;
    dst->owns_sb = 1;
    return 0;
}

/* Create a copy of src (convenience for callers that need a fresh state). */
int tlbf_state_clone(const tlbf_system *sys, const tlbf_state *src, tlbf_state **dst,
                     tlbf_error *err)
{
    tlbf_state *s = NULL;
    int rc = tlbf_sys_state_alloc(sys, &s, err);
    if (rc) return rc;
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
        st->scratch.vec_a[sys->sys_to_sb[i]] = q[i];
    return tlbf_sb_set_q(sys->sb, st->sb, st->scratch.vec_a, err);
}

int tlbf_state_set_u(const tlbf_system *sys, tlbf_state *st, const double *u, tlbf_error *err)
{
    if (!tlbf_all_finite(u, (size_t)sys->n))
        return tlbf_error_set(err, TLBF_ENUMERIC, "tlbf_state_set_u: u has NaN or Inf entries");
    for (int i = 0; i < sys->n; ++i)
        st->scratch.vec_b[sys->sys_to_sb[i]] = u[i];
    return tlbf_sb_set_u(sys->sb, st->sb, st->scratch.vec_b, err);
}

int tlbf_state_set_time(const tlbf_system *sys, tlbf_state *st, double t, tlbf_error *err)
{
    return tlbf_sb_set_time(sys->sb, st->sb, t, err);
}

void tlbf_state_get_q(const tlbf_system *sys, const tlbf_state *st, double *q)
{
    tlbf_sb_get_q(sys->sb, st->sb, st->scratch.vec_a);
    for (int i = 0; i < sys->n; ++i)
        q[i] = st->scratch.vec_a[sys->sys_to_sb[i]];
}

void tlbf_state_get_u(const tlbf_system *sys, const tlbf_state *st, double *u)
{
    tlbf_sb_get_u(sys->sb, st->sb, st->scratch.vec_b);
    for (int i = 0; i < sys->n; ++i)
        u[i] = st->scratch.vec_b[sys->sys_to_sb[i]];
}

double tlbf_state_get_time(const tlbf_system *sys, const tlbf_state *st)
{
    return tlbf_sb_get_time(sys->sb, st->sb);
}

/* Fill st->qd/ud (every description coordinate) from the state's system
 * coordinates: locked at default (speed 0), coupled dependents from their
 * couplings in dependency order when `all_dependents`, otherwise only the
 * kinematic-only ones. */
void tlbf_sys_fill_desc(const tlbf_system *sys, tlbf_state *st, int all_dependents)
{
    const tlbf_model_desc *d = &sys->desc;
    double *q_sb = st->scratch.vec_a, *u_sb = st->scratch.vec_b;
    tlbf_sb_get_q(sys->sb, st->sb, q_sb);
    tlbf_sb_get_u(sys->sb, st->sb, u_sb);
    for (int i = 0; i < d->n_coords; ++i) {
        int si = sys->desc_to_sys[i];
        if (si >= 0) {
            st->qd[i] = q_sb[sys->sys_to_sb[si]];
            st->ud[i] = u_sb[sys->sys_to_sb[si]];
        } else {
            st->qd[i] = d->coords[i].default_value;
            st->ud[i] = 0.0;
        }
    }
    for (int k = 0; k < sys->n_assemble; ++k) {
        const tlbf_coupling_desc *cp = &d->couplings[sys->assemble_order[k]];
        if (!all_dependents && sys->coord_kind[cp->dependent] != COORD_KINEMATIC) continue;
        double x[6];
        for (int a = 0; a < cp->n_independent; ++a)
            x[a] = st->qd[cp->independent[a]];
        st->qd[cp->dependent] = tlbf_function_value(&cp->function, x);
        double ud = 0.0;
        for (int a = 0; a < cp->n_independent; ++a) {
            double ui = st->ud[cp->independent[a]];
            if (ui != 0.0) ud += tlbf_function_derivative(&cp->function, x, 1, &a) * ui;
        }
        st->ud[cp->dependent] = ud;
    }
}

int tlbf_state_assemble(const tlbf_system *sys, tlbf_state *st, tlbf_error *err)
{
    tlbf_sys_fill_desc(sys, st, 1);
    double *q = st->scratch.vec_a, *u = st->scratch.vec_b;
    for (int i = 0; i < sys->n; ++i) {
        q[sys->sys_to_sb[i]] = st->qd[sys->sys_to_desc[i]];
        u[sys->sys_to_sb[i]] = st->ud[sys->sys_to_desc[i]];
    }
    if (!tlbf_all_finite(q, (size_t)sys->n) || !tlbf_all_finite(u, (size_t)sys->n))
        return tlbf_error_set(err, TLBF_ENUMERIC,
                              "tlbf_state_assemble: a coupling function gave NaN or Inf");
    int rc = tlbf_sb_set_q(sys->sb, st->sb, q, err);
    if (!rc) rc = tlbf_sb_set_u(sys->sb, st->sb, u, err);
    return rc;
}

int tlbf_state_desc_q(const tlbf_system *sys, tlbf_state *st, double *q_desc, double *u_desc)
{
    tlbf_sys_fill_desc(sys, st, 0);
    size_t nd = (size_t)sys->desc.n_coords;
    if (q_desc) memcpy(q_desc, st->qd, nd * sizeof *q_desc);
    if (u_desc) memcpy(u_desc, st->ud, nd * sizeof *u_desc);
    return 0;
}

/* -------------------------------------------------------------- integration */

struct tlbf_integrator {
    const tlbf_system *sys;
    tlbf_state *st;
    tlbf_sb_integrator *sb;
    tlbf_force_fn force;
    tlbf_aux_force_fn aux; /* instead of force, with auxiliary states */
    void *user;
    tlbf_state *view; /* wraps the bridge's view; scratch owned */
    double *tau;      /* n, system order */
    /* run limits (tlbf_integrator_set_limits) */
    tlbf_run_limits limits;
    char what[128];
    double t_end, wall_start, last_report;
    double t_start;   /* state time at set_limits */
    double t_reached; /* the latest time evaluated (stages of a rejected step go back) */
    int limit_hit;    /* 0, or TLBF_EMAXITER once a bound stopped the run */
    tlbf_error limit_err;
};

static double wall_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void tlbf_run_limits_resolve(tlbf_run_limits *lim)
{
    if (lim->max_steps <= 0) lim->max_steps = TLBF_DEFAULT_MAX_STEPS;
    if (lim->max_rows <= 0) lim->max_rows = TLBF_DEFAULT_MAX_ROWS;
    if (!(lim->max_wall_seconds > 0)) lim->max_wall_seconds = TLBF_DEFAULT_MAX_WALL_SECONDS;
    if (!(lim->progress_interval > 0)) lim->progress_interval = 1.0;
}

void tlbf_progress_format(const tlbf_progress *p, char *buf, size_t size)
{
    double pct = p->t_end > 0 ? 100.0 * p->t / p->t_end : 100.0;
    char left[64];
    if (isfinite(p->seconds_left))
        snprintf(left, sizeof left, "about %.0f s left", ceil(p->seconds_left));
    else
        snprintf(left, sizeof left, "time left unknown");
    snprintf(buf, size, "%s: t = %.4g of %.4g s (%.0f%%), %.3g simulated s per s, %s",
             p->what ? p->what : "simulation", p->t, p->t_end, pct, p->rate, left);
}

/* The bounds, checked at every dynamics evaluation (the only place the
 * bridge calls back while Simbody steps); a clock read costs ~1e-8 s against
 * ~1e-5 s for an evaluation. */
static int check_limits(tlbf_integrator *it, double t)
{
    long steps = 0;
    tlbf_sb_integrator_stats(it->sb, &steps, NULL);
    double now = wall_now(), wall = now - it->wall_start;
    const tlbf_run_limits *lim = &it->limits;
    if (steps >= lim->max_steps) {
        it->limit_hit = tlbf_error_set(
            &it->limit_err, TLBF_EMAXITER,
            "%s: the step limit of %ld integrator steps was reached at t = %.6g of %.6g s "
            "(raise max_steps: tlbf --max-steps N, or \"limits\": {\"max_steps\": N} in a "
            "scenario; docs/limits.md)",
            it->what, lim->max_steps, t, it->t_end);
        return TLBF_EMAXITER;
    }
    if (wall >= lim->max_wall_seconds) {
        it->limit_hit = tlbf_error_set(
            &it->limit_err, TLBF_EMAXITER,
            "%s: the wall-time limit of %g s was reached at t = %.6g of %.6g s (raise "
            "max_wall_seconds: tlbf --max-wall-seconds S, or \"limits\": {\"max_wall_seconds\": "
            "S} in a scenario; docs/limits.md)",
            it->what, lim->max_wall_seconds, t, it->t_end);
        return TLBF_EMAXITER;
    }
    if (t > it->t_reached) it->t_reached = t;
    if (lim->progress && now - it->last_report >= lim->progress_interval) {
        it->last_report = now;
        double tr = it->t_reached, rate = wall > 0 ? (tr - it->t_start) / wall : 0;
        tlbf_progress p = {it->what, tr,   it->t_end,
                           wall,     rate, rate > 0 ? (it->t_end - tr) / rate : INFINITY};
        lim->progress(lim->progress_user, &p);
    }
    return 0;
}

/* Both callbacks: limits first, then the user's forces in system order. */
static int call_user(tlbf_integrator *it, tlbf_sb_state *view, const double *z, double *tau_sb,
                     double *zdot)
{
    const tlbf_system *sys = it->sys;
    int rc = check_limits(it, tlbf_sb_get_time(sys->sb, view));
    if (rc || !(it->force || it->aux)) return rc;
    it->view->sb = view;
    memset(it->tau, 0, (size_t)sys->n * sizeof *it->tau);
    rc = it->aux ? it->aux(it->user, sys, it->view, z, it->tau, zdot)
                 : it->force(it->user, sys, it->view, it->tau);
    if (rc) return rc;
    for (int i = 0; i < sys->n; ++i)
        tau_sb[sys->sys_to_sb[i]] = it->tau[i];
    return 0;
}

static int force_trampoline(void *user, const tlbf_sb_model *m, tlbf_sb_state *view, double *tau_sb)
{
    (void)m;
    return call_user(user, view, NULL, tau_sb, NULL);
}

static int aux_trampoline(void *user, const tlbf_sb_model *m, tlbf_sb_state *view, const double *z,
                          double *tau_sb, double *zdot)
{
    (void)m;
    return call_user(user, view, z, tau_sb, zdot);
}

void tlbf_integrator_free(tlbf_integrator *it)
{
    if (!it) return;
    tlbf_sb_integrator_free(it->sb);
    tlbf_state_free(it->view);
    free(it->tau);
    free(it);
}

static int integrator_create(const tlbf_system *sys, tlbf_state *st,
                             const tlbf_sb_integrator_options *opt, tlbf_force_fn force,
                             tlbf_aux_force_fn aux, int n_z, const double *z0, void *user,
                             tlbf_integrator **out, tlbf_error *err)
{
    if (!sys || !st || !out)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_integrator_create: NULL argument");
    *out = NULL;
    tlbf_integrator *it = calloc(1, sizeof *it);
    if (!it) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    it->sys = sys;
    it->st = st;
    it->force = force;
    it->aux = aux;
    it->user = user;
    tlbf_run_limits_resolve(&it->limits);
    snprintf(it->what, sizeof it->what, "simulation");
    it->wall_start = it->last_report = wall_now();
    /* the trampoline always runs (also without a force) so the limits hold */
    it->tau = calloc((size_t)sys->n + 1, sizeof *it->tau);
    int rc = it->tau ? tlbf_sys_state_alloc(sys, &it->view, err)
                     : tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    if (!rc)
        rc = aux ? tlbf_sb_integrator_create_aux(sys->sb, st->sb, opt, n_z, z0, aux_trampoline, it,
                                                 &it->sb, err)
                 : tlbf_sb_integrator_create(sys->sb, st->sb, opt, force_trampoline, it, &it->sb,
                                             err);
    if (rc) {
        tlbf_integrator_free(it);
        return rc;
    }
    *out = it;
    return 0;
}

int tlbf_integrator_create(const tlbf_system *sys, tlbf_state *st,
                           const tlbf_sb_integrator_options *opt, tlbf_force_fn force, void *user,
                           tlbf_integrator **out, tlbf_error *err)
{
    return integrator_create(sys, st, opt, force, NULL, 0, NULL, user, out, err);
}

int tlbf_integrator_create_aux(const tlbf_system *sys, tlbf_state *st,
                               const tlbf_sb_integrator_options *opt, int n_z, const double *z0,
                               tlbf_aux_force_fn fn, void *user, tlbf_integrator **out,
                               tlbf_error *err)
{
    if (!fn) {
        if (out) *out = NULL;
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_integrator_create_aux: NULL callback");
    }
    return integrator_create(sys, st, opt, NULL, fn, n_z, z0, user, out, err);
}

int tlbf_integrator_get_z(const tlbf_integrator *it, double *z, tlbf_error *err)
{
    if (!it) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_integrator_get_z: NULL integrator");
    return tlbf_sb_integrator_get_z(it->sb, z, err);
}

int tlbf_integrator_set_limits(tlbf_integrator *it, const tlbf_run_limits *lim, const char *what,
                               double t_end, tlbf_error *err)
{
    if (!it) return tlbf_error_set(err, TLBF_EINVAL, "tlbf_integrator_set_limits: NULL integrator");
    tlbf_run_limits l = {0};
    if (lim) l = *lim;
    tlbf_run_limits_resolve(&l);
    it->limits = l;
    snprintf(it->what, sizeof it->what, "%s", what && what[0] ? what : "simulation");
    it->t_end = t_end;
    it->t_start = it->t_reached = tlbf_state_get_time(it->sys, it->st);
    it->wall_start = it->last_report = wall_now();
    return 0;
}

int tlbf_integrator_step_to(tlbf_integrator *it, double t, tlbf_error *err)
{
    if (it->t_end < t) it->t_end = t;
    int rc = tlbf_sb_integrator_step_to(it->sb, t, err);
    if (rc && it->limit_hit) {
        if (err) *err = it->limit_err;
        return it->limit_hit;
    }
    return rc;
}

void tlbf_integrator_stats(const tlbf_integrator *it, long *steps, long *evaluations)
{
    tlbf_sb_integrator_stats(it->sb, steps, evaluations);
}
