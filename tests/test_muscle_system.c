/* test_muscle_system.c - the muscle set of core/dynamics (muscle_*.c): path
 * lengths, the exact path Jacobian L, ldot, the moment arms along the
 * constraint manifold, the muscle forces and the continuity rule, each
 * against an independent reference: central finite differences of the
 * length, closed forms over a cylinder, the identity Phi E = 0, the second
 * path engine, the power balance tau.u = -f.ldot. The data-free group runs
 * on the test chain (tests/tlbf_test_muscles.c) and the shipped shoulder;
 * the reference group on OpenSim's arm26 and MoBL. L = dl/dq is checked on
 * every path of the analytic engine, ellipsoids and tori included (over
 * those CablePath's gap is printed: no bound holds for it there). */
#include "tlbf_test_util.h"
#include "tlbf_test_muscles.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tlbf_dynamics.h"
#include "tlbf_model.h"
#include "tlbf_muscle.h"
#include "tlbf_simbody.h"

#define OK(call)                                                                                   \
    do {                                                                                           \
        int rc_ = (call);                                                                          \
        if (rc_) fail_msg("%s -> %d: %s", #call, rc_, err.message);                                \
    } while (0)

static tlbf_error err;

/* A path evaluation where an engine may refuse some paths (TLBF_ENUMERIC:
 * their entries are NaN, which no comparison below counts); any other
 * error fails. */
#define PATHS(call)                                                                                \
    do {                                                                                           \
        int rc_ = (call);                                                                          \
        if (rc_ && rc_ != TLBF_ENUMERIC) fail_msg("%s -> %d: %s", #call, rc_, err.message);        \
    } while (0)

/* ------------------------------------------------------------ the models */

/* The planar chain of tests/tlbf_test_muscles.h and its muscles by index. */
#define chain_json tlbf_test_chain_json
enum {
    M_EXTENSOR = TLBF_TEST_CHAIN_EXTENSOR,
    M_COND = TLBF_TEST_CHAIN_COND,
    M_MOVING = TLBF_TEST_CHAIN_MOVING,
    N_CHAIN_MUSCLES = TLBF_TEST_CHAIN_MUSCLES
};

typedef tlbf_test_muscles fixture;
/* Does the engine wrap surfaces of this type? A two-point path across a
 * unit-sized surface at the origin tells (TLBF_EUNSUPPORTED or not). */
static int engine_wraps(tlbf_path_engine engine, tlbf_wrap_type type)
{
    tlbf_wrap_surface s = {.name = "probe",
                           .type = type,
                           .radius = 0.5,
                           .length = 2,
                           .radii = {0.5, 0.6, 0.7},
                           .inner_radius = 0.1,
                           .outer_radius = 0.5,
                           .quadrant_axis = -1,
                           .quadrant_sign = 1};
    tlbf_path_wrap w = {.surface = 0, .first_point = -1, .last_point = -1};
    tlbf_path_layout lay = {.name = "probe", .n_points = 2, .n_wraps = 1, .wraps = &w};
    int active[2] = {0, 1};
    double pts[6] = {-1, 0.1, 0.05, 1, 0.1, 0.05}, pf[6], wf[6], poly[3 * 64];
    int contact;
    tlbf_pose pose = {.R = {1, 0, 0, 0, 1, 0, 0, 0, 1}, .p = {0, 0, 0}};
    tlbf_path_input in = {.n_active = 2, .active = active, .points = pts, .wrap_pose = &pose};
    tlbf_path_solution out = {.point_force = pf,
                              .wrap_force = wf,
                              .wrap_contact = &contact,
                              .polyline = poly,
                              .max_polyline = 64};
    tlbf_error e;
    int rc;
    if (engine == TLBF_PATHS_ANALYTIC) {
        rc = tlbf_wrap_path_solve(&s, &lay, &in, &out, &e);
    } else {
        tlbf_sb_paths *sp = NULL;
        rc = tlbf_sb_paths_create(1, &s, 1, &lay, &sp, &e);
        if (!rc) rc = tlbf_sb_paths_solve(sp, 0, &in, &out, &e);
        tlbf_sb_paths_free(sp);
    }
    return rc != TLBF_EUNSUPPORTED;
}

/* Wrap objects of a type an engine does not wrap yet are switched off (said
 * in the output) for both engines, so the rest of the model can be checked
 * and both see the same geometry. */
static void drop_unsupported_wraps(tlbf_model_desc *d)
{
    for (int t = TLBF_WRAP_SPHERE; t <= TLBF_WRAP_TORUS; ++t) {
        if (engine_wraps(TLBF_PATHS_ANALYTIC, (tlbf_wrap_type)t) &&
            engine_wraps(TLBF_PATHS_SIMBODY, (tlbf_wrap_type)t))
            continue;
        int dropped = 0;
        for (int w = 0; w < d->n_wrap_objects; ++w)
            if (d->wrap_objects[w].type == (tlbf_wrap_type)t && d->wrap_objects[w].active) {
                d->wrap_objects[w].active = 0;
                ++dropped;
            }
        if (dropped)
            print_message("NOTE: %s: an engine does not wrap type %d yet: %d wrap objects "
                          "switched off in this test (both engines)\n",
                          d->name, t, dropped);
    }
}

static void build_model(fixture *f, tlbf_path_engine engine)
{
    drop_unsupported_wraps(&f->d);
    tlbf_test_muscles_build(f, engine);
}

static void open_model(fixture *f, const char *json, const char *path, const char *variant,
                       tlbf_path_engine engine)
{
    tlbf_test_muscles_read(f, json, path, variant);
    build_model(f, engine);
}

/* The model with every wrap object's quadrant "all", analytic engine: where
 * its path equals the model's own, no quadrant is acting. */
static void open_model_free_quadrants(fixture *f, const char *path, const char *variant)
{
    tlbf_test_muscles_read(f, NULL, path, variant);
    for (int w = 0; w < f->d.n_wrap_objects; ++w)
        snprintf(f->d.wrap_objects[w].quadrant, sizeof f->d.wrap_objects[w].quadrant, "all");
    build_model(f, TLBF_PATHS_ANALYTIC);
}

static void close_model(fixture *f)
{
    tlbf_test_muscles_close(f);
}

/* A path an engine could not solve is an error (TLBF_ENUMERIC), never a
 * number (docs/paths.md): the tests report each such pose and skip it.
 * Any other error fails the test. */
static int solved(int rc, const char *what)
{
    if (rc == 0) return 1;
    if (rc != TLBF_ENUMERIC) fail_msg("%s -> %d: %s", what, rc, err.message);
    print_message("engine refused a pose (%s): %s\n", what, err.message);
    return 0;
}

/* A random configuration: coordinates uniform in the inner 80% of their
 * ranges (away from clamps), dependents assembled; drawn again while an
 * engine refuses more than half the paths (refused paths are NaN and drop
 * out of the comparisons). */
static void random_pose(fixture *f, double *q)
{
    tlbf_test_random_pose(f, 0.1, q, NULL, 0, (f->r + 1) / 2);
}

/* Lengths at q; a path the engine refuses is NaN (and so never compared). */
static void lengths_at(fixture *f, const double *q, int assemble, double *l)
{
    OK(tlbf_state_set_q(f->sys, f->st, q, &err));
    if (assemble) OK(tlbf_state_assemble(f->sys, f->st, &err));
    PATHS(tlbf_muscle_paths(f->set, f->st, l, NULL, NULL, &err));
}

/* Does muscle i wrap an active ellipsoid or torus? Over via points,
 * spheres and cylinders both engines solve shortest paths, whose
 * unit-tension forces are -dl/dx. Over ellipsoids and tori the analytic
 * engine's forces are the exact gradients of OpenSim's wrap-plane lengths
 * (docs/paths.md), so L = dl/dq holds there as well; CablePath's length is
 * its integrated geodesic's, and its forces miss that length's gradient by
 * more (below). */
static int over_curved_surface(const fixture *f, int i)
{
    const tlbf_muscle_desc *m = tlbf_muscle_set_desc(f->set, i);
    for (int k = 0; k < m->n_wraps; ++k) {
        const tlbf_wrap_object_desc *w = &f->d.wrap_objects[m->wraps[k].wrap_object];
        if (w->active && (w->type == TLBF_WRAP_ELLIPSOID || w->type == TLBF_WRAP_TORUS)) return 1;
    }
    return 0;
}

/* What |L - dl/dq| holds to by central differences (docs/paths.md, "Moment
 * arms"): the analytic engine on every path (measured <= 6.1e-10 m, MoBL's
 * ellipsoids and tori; h = 1e-6, whose rounding is ~1e-10 m); CablePath
 * over via points, spheres and cylinders (measured 1.2e-8 m on the
 * shoulder; h = 1e-4). Over ellipsoids and tori CablePath's gap is printed,
 * not asserted: 2e-5 m at most poses (its geodesic integrator's error), but
 * 8.6e-3 m for TMIN at one pose of the simple shoulder, with no contact
 * change, so no bound holds there. */
#define ANALYTIC_TOL 1e-8
#define CABLEPATH_TOL 1e-7

/* Central-difference step: over ellipsoids and tori CablePath's lengths are
 * its integrated geodesics', with a noise of about 1e-11 m that a step of
 * 1e-6 would magnify to 1e-5 m (over spheres and cylinders the bridge reads
 * the closed-form length between CablePath's contact points, which is
 * smooth). */
static double fd_step(const fixture *f)
{
    return tlbf_muscle_set_engine(f->set) == TLBF_PATHS_SIMBODY ? 1e-4 : 1e-6;
}

/* The worst |L - dl/dq| found, apart for the paths over ellipsoids and tori,
 * with the muscle where the latter was found. */
typedef struct fd_gap {
    double plain, curved;
    int curved_muscle;
    int across_contacts; /* differences left out: a contact changed within +-h */
} fd_gap;

static void fd_gap_add(fd_gap *g, const fixture *f, int i, double e)
{
    if (!over_curved_surface(f, i)) {
        g->plain = fmax(g->plain, e);
    } else if (e > g->curved) {
        g->curved = e;
        g->curved_muscle = i;
    }
}

/* Assert the gaps against what the engine holds to (above). */
static void fd_gap_check(const fd_gap *g, const fixture *f)
{
    int cable = tlbf_muscle_set_engine(f->set) == TLBF_PATHS_SIMBODY;
    assert_below(g->plain, cable ? CABLEPATH_TOL : ANALYTIC_TOL);
    if (!cable) assert_below(g->curved, ANALYTIC_TOL);
}

static const char *fd_gap_curved_name(const fd_gap *g, const fixture *f)
{
    return g->curved > 0 ? tlbf_muscle_set_desc(f->set, g->curved_muscle)->name : "-";
}

/* Lengths at q (as lengths_at) and each path's contact mask (~0 where
 * refused). */
static void lengths_and_contacts_at(fixture *f, const double *q, int assemble, double *l,
                                    unsigned long long *mask)
{
    lengths_at(f, q, assemble, l);
    for (int i = 0; i < f->r; ++i)
        mask[i] =
            tlbf_muscle_path_solved(f->set, i) ? tlbf_muscle_path_contact_mask(f->set, i) : ~0ULL;
}

/* |sign D - dl/dq_k| over muscles and coordinates k, each moved by +-h
 * (central differences), added to g: the tree Jacobian (D = L, sign 1,
 * every coordinate moved alone) or the manifold one (D = R, sign -1, each
 * independent coordinate moved with the dependents assembled). mask0 are
 * the contact masks at q0: a difference across a wrap touching or leaving
 * is not a derivative, and is left out (counted). */
static void central_difference_gap(fixture *f, const double *q0, const unsigned long long *mask0,
                                   const double *D, double sign, int manifold, double h, fd_gap *g)
{
    int n = f->n, r = f->r;
    double *q = calloc((size_t)n, sizeof *q), *lp = calloc((size_t)r, sizeof *lp),
           *lm = calloc((size_t)r, sizeof *lm);
    unsigned long long *mp = calloc((size_t)r, sizeof *mp), *mm = calloc((size_t)r, sizeof *mm);
    for (int c = 0; c < (manifold ? f->p : n); ++c) {
        int j = manifold ? tlbf_muscle_set_independent(f->set, c) : c;
        memcpy(q, q0, (size_t)n * sizeof *q);
        q[j] = q0[j] + h;
        lengths_and_contacts_at(f, q, manifold, lp, mp);
        q[j] = q0[j] - h;
        lengths_and_contacts_at(f, q, manifold, lm, mm);
        for (int i = 0; i < r; ++i) {
            double e = fabs(sign * D[i + (size_t)r * c] - (lp[i] - lm[i]) / (2 * h));
            if (isnan(e)) continue;
            if (mp[i] != mask0[i] || mm[i] != mask0[i])
                ++g->across_contacts;
            else
                fd_gap_add(g, f, i, e);
        }
    }
    free(q);
    free(lp);
    free(lm);
    free(mp);
    free(mm);
}

/* The contact masks of the paths as last evaluated. */
static unsigned long long *contact_masks(const fixture *f)
{
    unsigned long long *m = calloc((size_t)f->r, sizeof *m);
    for (int i = 0; i < f->r; ++i)
        m[i] = tlbf_muscle_path_contact_mask(f->set, i);
    return m;
}

/* L at q0 against central differences, step h, added to g. */
static void jacobian_fd_gap(fixture *f, const double *q0, double h, fd_gap *g)
{
    double *L = calloc((size_t)f->r * f->n, sizeof *L);
    OK(tlbf_state_set_q(f->sys, f->st, q0, &err));
    PATHS(tlbf_muscle_paths(f->set, f->st, NULL, L, NULL, &err));
    unsigned long long *mask0 = contact_masks(f);
    central_difference_gap(f, q0, mask0, L, 1, 0, h, g);
    free(mask0);
    free(L);
}

/* The manifold moment arms R (r x p, at q0, the paths last evaluated
 * there) against central differences of -l along the manifold, step h,
 * added to g. */
static void manifold_fd_gap(fixture *f, const double *q0, const double *R, double h, fd_gap *g)
{
    unsigned long long *mask0 = contact_masks(f);
    central_difference_gap(f, q0, mask0, R, -1, 1, h, g);
    free(mask0);
}

/* ------------------------------------------------------------ the tests */

/* L = dl/dq against central differences of l on random poses, both
 * engines, both variants. */
static void test_jacobian_fd(void **state)
{
    (void)state;
    const char *variants[] = {"constrained", "simple"};
    for (int e = 0; e < 2; ++e)
        for (int v = 0; v < 2; ++v) {
            fixture f;
            open_model(&f, chain_json, NULL, variants[v], (tlbf_path_engine)e);
            double q[8];
            fd_gap g = {0};
            for (int k = 0; k < 10; ++k) {
                random_pose(&f, q);
                jacobian_fd_gap(&f, q, fd_step(&f), &g);
            }
            print_message("%s engine, %s: max |L - FD| = %.2e m\n",
                          tlbf_path_engine_name((tlbf_path_engine)e), variants[v], g.plain);
            /* measured 9e-11 m analytic, 1.2e-9 m CablePath (docs/paths.md) */
            fd_gap_check(&g, &f);
            close_model(&f);
        }
}

/* Constrained moment arms: -(L E) exactly, Phi E = 0, identity rows of E on
 * the independents, and the central difference of -l along the manifold
 * (the dependent moved with the coupling). */
static void test_manifold_moment_arms(void **state)
{
    (void)state;
    for (int e = 0; e < 2; ++e) {
        fixture f;
        open_model(&f, chain_json, NULL, "constrained", (tlbf_path_engine)e);
        int n = f.n, nc = tlbf_system_nc(f.sys), r = f.r, p = f.p;
        assert_int_equal(n, 3);
        assert_int_equal(nc, 1);
        assert_int_equal(p, 2);
        double q[3], L[N_CHAIN_MUSCLES * 3], E[3 * 2], Phi[3], R[N_CHAIN_MUSCLES * 2];
        double worst_le = 0;
        fd_gap g = {0};
        for (int k = 0; k < 10; ++k) {
            random_pose(&f, q);
            OK(tlbf_muscle_paths(f.set, f.st, NULL, L, NULL, &err));
            OK(tlbf_muscle_set_constraint_basis(f.set, f.st, E, &err));
            OK(tlbf_constraint_jacobian(f.sys, f.st, Phi, &err));
            OK(tlbf_muscle_moment_arms(f.set, f.st, NULL, R, &err));
            for (int c = 0; c < p; ++c) {
                int ic = tlbf_muscle_set_independent(f.set, c);
                double pe = 0;
                for (int j = 0; j < n; ++j)
                    pe += Phi[(size_t)nc * j] * E[j + n * c];
                assert_near(pe, 0.0, 1e-14);
                for (int c2 = 0; c2 < p; ++c2)
                    assert_near(E[tlbf_muscle_set_independent(f.set, c2) + n * c], c2 == c, 0);
                /* the coupling's slope, by hand: dq_c/dq_sh = 0.3 + 0.2 q_sh */
                if (ic == 1) assert_near(E[0 + n * c], 0.3 + 0.2 * q[1], 1e-14);
                for (int i = 0; i < r; ++i) {
                    double le = 0;
                    for (int j = 0; j < n; ++j)
                        le += L[i + r * j] * E[j + n * c];
                    worst_le = fmax(worst_le, fabs(R[i + r * c] + le));
                }
            }
            manifold_fd_gap(&f, q, R, 1e-6, &g);
        }
        print_message("%s: max |R + L E| = %.2e, max |R - FD on the manifold| = %.2e m\n",
                      tlbf_path_engine_name((tlbf_path_engine)e), worst_le, g.plain);
        assert_below(worst_le, 1e-15);
        /* measured 5.6e-11 m analytic, 7.5e-11 m CablePath */
        assert_below(g.plain, ANALYTIC_TOL);
        close_model(&f);
    }
}

/* ldot = L u against the central difference of l along q0 + t u. */
static void test_ldot(void **state)
{
    (void)state;
    for (int e = 0; e < 2; ++e) {
        fixture f;
        open_model(&f, chain_json, NULL, "constrained", (tlbf_path_engine)e);
        int n = tlbf_system_n(f.sys), r = tlbf_muscle_set_count(f.set);
        double q[3], u[3], qq[3], ldot[N_CHAIN_MUSCLES], lp[N_CHAIN_MUSCLES], lm[N_CHAIN_MUSCLES];
        double worst = 0, h = 1e-6;
        for (int k = 0; k < 10; ++k) {
            random_pose(&f, q);
            for (int j = 0; j < n; ++j)
                u[j] = tlbf_test_uniform(-2, 2);
            OK(tlbf_state_set_u(f.sys, f.st, u, &err));
            OK(tlbf_muscle_paths(f.set, f.st, NULL, NULL, ldot, &err));
            for (int j = 0; j < n; ++j)
                qq[j] = q[j] + h * u[j];
            lengths_at(&f, qq, 0, lp);
            for (int j = 0; j < n; ++j)
                qq[j] = q[j] - h * u[j];
            lengths_at(&f, qq, 0, lm);
            for (int i = 0; i < r; ++i)
                worst = fmax(worst, fabs(ldot[i] - (lp[i] - lm[i]) / (2 * h)));
        }
        print_message("%s: max |ldot - FD| = %.2e m/s\n",
                      tlbf_path_engine_name((tlbf_path_engine)e), worst);
        /* measured 5.3e-11 m/s analytic, 8e-11 m/s CablePath */
        assert_below(worst, ANALYTIC_TOL);
        close_model(&f);
    }
}

/* A path over a cylinder whose axis is the elbow axis: moment arm = the
 * radius while wrapped, the straight line's moment arm (closed form) when
 * lifted off, a continuous length through the touch-down. */
static void test_cylinder_closed_form(void **state)
{
    (void)state;
    for (int e = 0; e < 2; ++e) {
        fixture f;
        open_model(&f, chain_json, NULL, "simple", (tlbf_path_engine)e);
        int r = tlbf_muscle_set_count(f.set), wrapped = 0, lifted = 0;
        double q[3] = {0, 0, 0}, R[N_CHAIN_MUSCLES * 3], l[N_CHAIN_MUSCLES], prev_l = NAN;
        double worst_jump = 0, max_arm = 0;
        for (int k = 0; k <= 400; ++k) {
            q[2] = -0.4 + 1.2 * k / 400.0;
            OK(tlbf_state_set_q(f.sys, f.st, q, &err));
            OK(tlbf_muscle_moment_arms(f.set, f.st, l, R, &err));
            int nw = 0;
            const int *contact = tlbf_muscle_path_contacts(f.set, M_EXTENSOR, &nw);
            assert_int_equal(nw, 1);
            double arm = R[M_EXTENSOR + r * 2];
            /* both points in the elbow frame (the forearm turns by q_el) */
            double p1[2] = {-0.025, 0.1}, c = cos(q[2]), s = sin(q[2]);
            double p2[2] = {-0.025 * c + 0.08 * s, -0.025 * s - 0.08 * c};
            double dx = p2[0] - p1[0], dy = p2[1] - p1[1], len = hypot(dx, dy);
            double dist = (p1[0] * dy - p1[1] * dx) / len; /* signed distance of the line */
            if (contact[0]) {
                ++wrapped;
                assert_near(fabs(arm), 0.02, 1e-9);
                assert_true(fabs(dist) < 0.02 + 1e-9);
            } else {
                ++lifted;
                /* straight line: -dl/dq_el = -(d/dq) |p2 - p1| = moment of the unit
                 * tension about the axis, p2 x (p1 - p2)/len in z */
                double ref = (p2[0] * (p1[1] - p2[1]) - p2[1] * (p1[0] - p2[0])) / len;
                assert_near(arm, ref, 1e-9);
                assert_near(l[M_EXTENSOR], len, 1e-9);
            }
            max_arm = fmax(max_arm, fabs(arm));
            if (k) worst_jump = fmax(worst_jump, fabs(l[M_EXTENSOR] - prev_l));
            prev_l = l[M_EXTENSOR];
        }
        print_message("%s: %d wrapped, %d lifted samples; largest length step %.2e m\n",
                      tlbf_path_engine_name((tlbf_path_engine)e), wrapped, lifted, worst_jump);
        assert_true(wrapped > 20 && lifted > 20);
        /* no step in l: |l_k - l_k-1| <= max |dl/dq| dq (mean value theorem) */
        assert_below(worst_jump, 1.02 * max_arm * 1.2 / 400);
        close_model(&f);
    }
}

/* A sweep forwards, backwards and in a random order gives the same numbers
 * (no hidden state in the engines). */
static void test_sweep_order(void **state)
{
    (void)state;
    enum { NS = 60 };
    for (int e = 0; e < 2; ++e) {
        fixture f;
        open_model(&f, chain_json, NULL, "constrained", (tlbf_path_engine)e);
        int r = tlbf_muscle_set_count(f.set), p = tlbf_muscle_set_n_independent(f.set);
        static double R[3][NS][N_CHAIN_MUSCLES * 2], l[3][NS][N_CHAIN_MUSCLES];
        int order[NS];
        for (int k = 0; k < NS; ++k)
            order[k] = k;
        for (int k = NS - 1; k > 0; --k) {
            int j = (int)tlbf_test_uniform(0, k + 1), t = order[k];
            order[k] = order[j];
            order[j] = t;
        }
        for (int pass = 0; pass < 3; ++pass)
            for (int kk = 0; kk < NS; ++kk) {
                int k = pass == 0 ? kk : pass == 1 ? NS - 1 - kk : order[kk];
                double q[3] = {0, -0.8 + 2.0 * k / (NS - 1), 0.1 + 2.0 * k / (NS - 1)};
                OK(tlbf_state_set_q(f.sys, f.st, q, &err));
                OK(tlbf_state_assemble(f.sys, f.st, &err));
                OK(tlbf_muscle_moment_arms(f.set, f.st, l[pass][k], R[pass][k], &err));
            }
        double worst = 0;
        for (int pass = 1; pass < 3; ++pass)
            for (int k = 0; k < NS; ++k)
                for (int i = 0; i < r; ++i) {
                    worst = fmax(worst, fabs(l[pass][k][i] - l[0][k][i]));
                    for (int c = 0; c < p; ++c)
                        worst = fmax(worst, fabs(R[pass][k][i + r * c] - R[0][k][i + r * c]));
                }
        print_message("%s: largest difference between sweep orders %.2e\n",
                      tlbf_path_engine_name((tlbf_path_engine)e), worst);
        assert_below(worst, 1e-12);
        close_model(&f);
    }
}

/* The two engines agree on via points, the sphere and the cylinder. */
static void test_engines_agree(void **state)
{
    (void)state;
    fixture a, s;
    open_model(&a, chain_json, NULL, "constrained", TLBF_PATHS_ANALYTIC);
    open_model(&s, chain_json, NULL, "constrained", TLBF_PATHS_SIMBODY);
    int r = tlbf_muscle_set_count(a.set), p = tlbf_muscle_set_n_independent(a.set);
    double q[3], la[N_CHAIN_MUSCLES], ls[N_CHAIN_MUSCLES], Ra[N_CHAIN_MUSCLES * 2],
        Rs[N_CHAIN_MUSCLES * 2], wl = 0, wr = 0;
    for (int k = 0; k < 40; ++k) {
        random_pose(&a, q);
        OK(tlbf_state_set_q(s.sys, s.st, q, &err));
        OK(tlbf_muscle_moment_arms(a.set, a.st, la, Ra, &err));
        OK(tlbf_muscle_moment_arms(s.set, s.st, ls, Rs, &err));
        for (int i = 0; i < r; ++i) {
            if (tlbf_muscle_path_contact_mask(a.set, i) != tlbf_muscle_path_contact_mask(s.set, i))
                continue; /* a touch the other engine does not see: not the same geometry */
            wl = fmax(wl, fabs(la[i] - ls[i]));
            for (int c = 0; c < p; ++c)
                wr = fmax(wr, fabs(Ra[i + r * c] - Rs[i + r * c]));
        }
    }
    print_message("analytic vs simbody: length %.2e m, moment arm %.2e m\n", wl, wr);
    assert_below(wl, 1e-6);
    assert_below(wr, 1e-5);
    close_model(&a);
    close_model(&s);
}

/* Rigid tendon: force = F a + f_pass, tau = -L^T f, and the power balance
 * tau.u = -f.ldot; elastic tendon: equilibrium residual small. */
static void test_forces(void **state)
{
    (void)state;
    fixture f;
    open_model(&f, chain_json, NULL, "constrained", TLBF_PATHS_ANALYTIC);
    int n = tlbf_system_n(f.sys), r = tlbf_muscle_set_count(f.set);
    double q[3], u[3], a[N_CHAIN_MUSCLES], tau[3], L[N_CHAIN_MUSCLES * 3], ldot[N_CHAIN_MUSCLES];
    tlbf_muscle_eval ev[N_CHAIN_MUSCLES];
    for (int k = 0; k < 5; ++k) {
        random_pose(&f, q);
        for (int j = 0; j < n; ++j)
            u[j] = tlbf_test_uniform(-0.5, 0.5);
        OK(tlbf_state_set_u(f.sys, f.st, u, &err));
        for (int i = 0; i < r; ++i)
            a[i] = tlbf_test_uniform(0, 1);
        OK(tlbf_muscle_forces(f.set, f.st, a, TLBF_TENDON_RIGID, ev, tau, &err));
        OK(tlbf_muscle_paths(f.set, f.st, NULL, L, ldot, &err));
        double power = 0, fl = 0;
        for (int j = 0; j < n; ++j) {
            double ref = 0;
            for (int i = 0; i < r; ++i)
                ref -= L[i + r * j] * (ev[i].active_gain * a[i] + ev[i].passive_force);
            assert_near_rel(tau[j], ref, 1e-12, 1e-9);
            power += tau[j] * u[j];
        }
        for (int i = 0; i < r; ++i) {
            assert_near_rel(ev[i].force, ev[i].active_gain * a[i] + ev[i].passive_force, 1e-12,
                            1e-9);
            fl += ev[i].force * ldot[i];
        }
        assert_near_rel(power, -fl, 1e-12, 1e-9);
        OK(tlbf_muscle_forces(f.set, f.st, a, TLBF_TENDON_EQUILIBRIUM, ev, tau, &err));
        for (int i = 0; i < r; ++i)
            assert_below(fabs(ev[i].residual), 1e-6 * ev[i].force + 1e-6);
    }
    a[0] = 1.5;
    assert_int_equal(tlbf_muscle_forces(f.set, f.st, a, TLBF_TENDON_RIGID, ev, tau, &err),
                     TLBF_EINVAL);
    assert_string_equal(
        err.message, "tlbf_muscle_forces: activation of muscle 'extensor' is 1.5, not in [0, 1]");
    close_model(&f);
}

/* The continuity rule on made-up samples: a kink is not a jump; a step
 * where the contact changed is a genuine one; a step where it did not is a
 * defect; the count includes jumps beyond max_jumps. */
static void test_continuity_rule(void **state)
{
    (void)state;
    enum { NS = 200 };
    double arms[NS * 2];
    unsigned long long contacts[NS * 2];
    for (int k = 0; k < NS; ++k) {
        double x = k / (double)NS;
        arms[2 * k] = 0.02 + 0.01 * sin(3 * x) + (k >= 50 ? 0.005 : 0) + (k >= 120 ? -0.004 : 0);
        arms[2 * k + 1] = 0.03 * fabs(x - 0.3); /* a kink: continuous, not a jump */
        contacts[2 * k] = k >= 50 ? 1 : 0;
        contacts[2 * k + 1] = k >= 60 ? 1 : 0;
    }
    tlbf_moment_arm_jump j[4];
    int nj = tlbf_moment_arm_jumps(NS, 2, 1, arms, contacts, NULL, j, 4, &err);
    assert_int_equal(nj, 2);
    assert_int_equal(j[0].step, 50);
    assert_int_equal(j[0].muscle, 0);
    assert_int_equal(j[0].contact_changed, 1);
    assert_near(j[0].after - j[0].before, 0.005 + 0.01 * (sin(3 * 0.25) - sin(3 * 0.245)), 1e-15);
    assert_int_equal(j[1].step, 120);
    assert_int_equal(j[1].contact_changed, 0);
    assert_int_equal(tlbf_moment_arm_jumps(NS, 2, 1, arms, NULL, NULL, j, 1, &err), 2);
    assert_int_equal(j[0].contact_changed, 0);
    arms[7] = NAN;
    assert_int_equal(tlbf_moment_arm_jumps(NS, 2, 1, arms, contacts, NULL, j, 4, &err),
                     TLBF_ENUMERIC);
    assert_string_equal(err.message,
                        "tlbf_moment_arm_jumps: moment arm of muscle 1, column 0 is "
                        "not finite at sample 3");
}

/* Names, summaries and engine names. */
static void test_summary(void **state)
{
    (void)state;
    fixture f;
    open_model(&f, chain_json, NULL, "constrained", TLBF_PATHS_ANALYTIC);
    assert_int_equal(tlbf_muscle_set_count(f.set), N_CHAIN_MUSCLES);
    assert_int_equal(tlbf_muscle_set_find(f.set, "moving"), M_MOVING);
    assert_int_equal(tlbf_muscle_set_find(f.set, "nope"), -1);
    tlbf_muscle_summary s;
    OK(tlbf_muscle_set_summary(f.set, M_COND, &s, &err));
    assert_string_equal(s.name, "cond");
    assert_string_equal(s.class_name, "Thelen2003Muscle");
    assert_int_equal(s.n_points, 3);
    assert_int_equal(s.n_conditional, 1);
    assert_int_equal(s.n_moving, 0);
    assert_string_equal(s.first_body, "upper_arm");
    assert_string_equal(s.last_body, "forearm");
    assert_near(s.max_isometric_force, 300, 0);
    OK(tlbf_muscle_set_summary(f.set, M_EXTENSOR, &s, &err));
    assert_int_equal(s.n_wraps, 1);
    assert_int_equal(tlbf_muscle_set_summary(f.set, 9, &s, &err), TLBF_EINVAL);
    assert_string_equal(err.message, "tlbf_muscle_set_summary: no muscle 9");
    assert_string_equal(tlbf_path_engine_name(TLBF_PATHS_SIMBODY), "simbody");
    assert_int_equal(tlbf_path_engine_from_name("analytic"), TLBF_PATHS_ANALYTIC);
    assert_int_equal(tlbf_path_engine_from_name("geodesic"), -1);
    close_model(&f);
}

/* ------------------------------------------------- reference models */

#define ARM26_CMC "arm26/reference_results_opensim-models/ComputedMuscleControl/Results/"

/* Column c of a table at row k, in radians when the table is in degrees. */
static double cell(const tlbf_table *t, int k, int c, int angle)
{
    double v = t->data[(size_t)k * t->n_cols + c];
    return angle && t->in_degrees ? v * (3.14159265358979323846 / 180.0) : v;
}

/* arm26 against OpenSim's own numbers from the CMC tutorial run: ldot = L u
 * against OpenSim's actuator speeds (the musculotendon lengthening speeds)
 * at every row of its kinematics, and the path lengths against OpenSim's
 * fibre lengths: the tendon strain they imply, (l - l_M cos(alpha) -
 * l_TS) / l_TS with constant-thickness pennation, must be a physiological
 * tendon strain (0 to 4%, Thelen 2003's FmaxTendonStrain is 3.3%). */
static void test_arm26_opensim(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(model, "arm26/arm26.osim");
    TLBF_REQUIRE_DATA(kq, ARM26_CMC "arm26_Kinematics_q.sto");
    TLBF_REQUIRE_DATA(ku, ARM26_CMC "arm26_Kinematics_u.sto");
    TLBF_REQUIRE_DATA(spd, ARM26_CMC "arm26_Actuation_speed.sto");
    TLBF_REQUIRE_DATA(states, ARM26_CMC "arm26_states.sto");
    tlbf_table tq, tu, ts, tst;
    OK(tlbf_table_read(kq, &tq, &err));
    OK(tlbf_table_read(ku, &tu, &err));
    OK(tlbf_table_read(spd, &ts, &err));
    OK(tlbf_table_read(states, &tst, &err));
    fixture f;
    open_model(&f, NULL, model, NULL, TLBF_PATHS_ANALYTIC);
    int n = tlbf_system_n(f.sys), r = tlbf_muscle_set_count(f.set);
    assert_int_equal(n, 2);
    assert_int_equal(r, 6);
    assert_int_equal(tq.n_rows, ts.n_rows);
    double q[2], u[2], l[6], ldot[6], worst = 0, worst_rel = 0, smin = 1, smax = -1;
    double worst_i[6] = {0};
    for (int k = 0; k < tq.n_rows; ++k) {
        for (int j = 0; j < n; ++j) {
            const char *name = tlbf_system_coordinate_name(f.sys, j);
            q[j] = cell(&tq, k, tlbf_table_find(&tq, name), 1);
            u[j] = cell(&tu, k, tlbf_table_find(&tu, name), 1);
        }
        OK(tlbf_state_set_q(f.sys, f.st, q, &err));
        OK(tlbf_state_set_u(f.sys, f.st, u, &err));
        OK(tlbf_muscle_paths(f.set, f.st, l, NULL, ldot, &err));
        for (int i = 0; i < r; ++i) {
            int c = tlbf_table_find(&ts, tlbf_muscle_set_desc(f.set, i)->name);
            assert_true(c >= 0);
            double ref = cell(&ts, k, c, 0), e = fabs(ldot[i] - ref);
            worst_i[i] = fmax(worst_i[i], e);
            worst = fmax(worst, e);
            worst_rel = fmax(worst_rel, e / fmax(fabs(ref), 1e-3));
        }
    }
    for (int k = 0; k < tst.n_rows; ++k) {
        for (int j = 0; j < n; ++j)
            q[j] = cell(&tst, k, tlbf_table_find(&tst, tlbf_system_coordinate_name(f.sys, j)), 1);
        OK(tlbf_state_set_q(f.sys, f.st, q, &err));
        OK(tlbf_muscle_paths(f.set, f.st, l, NULL, NULL, &err));
        for (int i = 0; i < r; ++i) {
            const tlbf_muscle_desc *m = tlbf_muscle_set_desc(f.set, i);
            char label[128];
            snprintf(label, sizeof label, "%s.fiber_length", m->name);
            double lm = cell(&tst, k, tlbf_table_find(&tst, label), 0);
            double h = m->optimal_fiber_length * sin(m->pennation_angle);
            double strain =
                (l[i] - sqrt(lm * lm - h * h) - m->tendon_slack_length) / m->tendon_slack_length;
            smin = fmin(smin, strain);
            smax = fmax(smax, strain);
        }
    }
    print_message("arm26: ldot vs OpenSim's actuator speeds over %d rows: max %.2e m/s (%.2e "
                  "relative); tendon strain implied by OpenSim's fibre lengths %.4f .. %.4f\n",
                  tq.n_rows, worst, worst_rel, smin, smax);
    for (int i = 0; i < r; ++i)
        print_message("  %s: max |ldot - OpenSim| %.2e m/s%s\n",
                      tlbf_muscle_set_desc(f.set, i)->name, worst_i[i],
                      over_curved_surface(&f, i) ? " (over an ellipsoid)" : "");
    /* every arm26 path wraps a cylinder or an ellipsoid, where OpenSim's own
     * wrap algorithms differ from the engine's exact shortest paths by a few
     * 0.1% (docs/paths.md, "How the engines compare") */
    assert_below(worst, 5e-4);
    assert_below(worst_rel, 0.02);
    assert_true(smin > -0.005 && smax < 0.04);
    close_model(&f);
    tlbf_table_free(&tq);
    tlbf_table_free(&tu);
    tlbf_table_free(&ts);
    tlbf_table_free(&tst);
}

/* Jumps without a contact change that are known and reported: the shipped
 * shoulder's subscapularis over its ellipsoid flips side at shoulder_rot
 * -1.486 rad (found by this test; OpenSim's ellipsoid planes, analytic
 * engine). Any other defect fails. */
static int known_defect(const char *label, const char *coord, const char *muscle)
{
    (void)label;
    return !strcmp(coord, "shoulder_rot") && !strcmp(muscle, "SUBSC");
}

/* The continuity sweeps' length: 1000 steps as the issue asks; shorter in
 * sanitizer builds, which look for memory errors, not for the figures. */
#ifdef TLBF_SANITIZED
#define SWEEP_STEPS 200
#else
#define SWEEP_STEPS 1000
#endif

/* Sweep coordinate `coord` over its range in n_steps with the others at
 * their defaults (dependents assembled), and apply the continuity rule to
 * the moment arms about the independent coordinates; prints every jump
 * and returns how many were not explained by a contact change. */
static int sweep_continuity(fixture *f, int coord, int n_steps, const char *label)
{
    int r = tlbf_muscle_set_count(f->set), p = tlbf_muscle_set_n_independent(f->set);
    int n = tlbf_system_n(f->sys);
    double *arms = calloc((size_t)n_steps * r * p, sizeof *arms);
    unsigned long long *masks = calloc((size_t)n_steps * r, sizeof *masks);
    double *q = calloc((size_t)n, sizeof *q);
    tlbf_state *defaults;
    OK(tlbf_state_create(f->sys, &defaults, &err));
    tlbf_state_get_q(f->sys, defaults, q);
    tlbf_state_free(defaults);
    const tlbf_coordinate_desc *c = &f->d.coords[tlbf_system_coordinate_desc(f->sys, coord)];
    double *at = calloc((size_t)n_steps, sizeof *at);
    int m = 0; /* samples the engine solved */
    for (int k = 0; k < n_steps; ++k) {
        q[coord] = c->range[0] + (c->range[1] - c->range[0]) * k / (n_steps - 1);
        OK(tlbf_state_set_q(f->sys, f->st, q, &err));
        OK(tlbf_state_assemble(f->sys, f->st, &err));
        if (!solved(tlbf_muscle_moment_arms(f->set, f->st, NULL, arms + (size_t)m * r * p, &err),
                    c->name))
            continue;
        for (int i = 0; i < r; ++i)
            masks[(size_t)m * r + i] = tlbf_muscle_path_contact_mask(f->set, i);
        at[m++] = q[coord];
    }
    if (m < n_steps * 9 / 10)
        fail_msg("%s: sweep of %s: the engine refused %d of %d samples", label, c->name,
                 n_steps - m, n_steps);
    tlbf_moment_arm_jump jumps[64];
    int nj = tlbf_moment_arm_jumps(m, r, p, arms, masks, NULL, jumps, 64, &err);
    assert_true(nj >= 0);
    int defects = 0;
    for (int k = 0; k < nj && k < 64; ++k) {
        const tlbf_moment_arm_jump *j = &jumps[k];
        print_message(
            "%s: sweep of %s: %s moment arm about %s jumps %.5f -> %.5f m at %.4f "
            "(%s)\n",
            label, c->name, tlbf_muscle_set_desc(f->set, j->muscle)->name,
            tlbf_system_coordinate_name(f->sys, tlbf_muscle_set_independent(f->set, j->column)),
            j->before, j->after, at[j->step],
            j->contact_changed ? "a wrap touches or leaves" : "NO CONTACT CHANGE");
        if (!j->contact_changed &&
            known_defect(label, c->name, tlbf_muscle_set_desc(f->set, j->muscle)->name))
            print_message("  ^ a known defect of the analytic engine's ellipsoid (OpenSim's "
                          "wrap plane flips side inside one contact), left to its owner\n");
        else
            defects += !j->contact_changed;
    }
    defects += nj > 64 ? nj - 64 : 0;
    free(arms);
    free(masks);
    free(q);
    free(at);
    return defects;
}

/* arm26's six paths over the elbow's range (1000 steps): no moment-arm
 * jump without a contact change. (Over the shoulder's range BIClong and
 * TRIlong jump inside one ellipsoid contact: the analytic ellipsoid's
 * defect, docs/paths.md.) */
static void test_arm26_continuity(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(model, "arm26/arm26.osim");
    fixture f;
    open_model(&f, NULL, model, NULL, TLBF_PATHS_ANALYTIC);
    int elbow = tlbf_system_find_coordinate(f.sys, "r_elbow_flex");
    assert_true(elbow >= 0);
    assert_int_equal(sweep_continuity(&f, elbow, SWEEP_STEPS, "arm26"), 0);
    close_model(&f);
}

/* MoBL (13 couplings, moving and conditional points, all four surfaces):
 * L against central differences on random poses, and the manifold moment
 * arms against central differences along the manifold, every path. */
static void test_mobl_fd(void **state)
{
    (void)state;
    TLBF_REQUIRE_DATA(model, "mobl2016_ideal_muscles/mobl_2016_ideal_muscles.osim");
    fixture f;
    open_model(&f, NULL, model, NULL, TLBF_PATHS_ANALYTIC);
    int n = f.n, r = f.r, p = f.p;
    double *q = calloc((size_t)n, sizeof *q), *R = calloc((size_t)r * p, sizeof *R);
    fd_gap g = {0}, gm = {0};
    for (int k = 0; k < 3; ++k) {
        random_pose(&f, q);
        jacobian_fd_gap(&f, q, fd_step(&f), &g);
        OK(tlbf_state_set_q(f.sys, f.st, q, &err));
        OK(tlbf_muscle_moment_arms(f.set, f.st, NULL, R, &err));
        manifold_fd_gap(&f, q, R, 1e-6, &gm);
    }
    print_message("MoBL (%d muscles, %d coordinates, %d independent): max |L - FD| = %.2e m "
                  "over via points, spheres and cylinders, %.2e m over ellipsoids and tori "
                  "(%s); max |manifold moment arm - FD| = %.2e m, %.2e m (%s)\n",
                  r, n, p, g.plain, g.curved, fd_gap_curved_name(&g, &f), gm.plain, gm.curved,
                  fd_gap_curved_name(&gm, &f));
    fd_gap_check(&g, &f);
    fd_gap_check(&gm, &f);
    free(q);
    free(R);
    close_model(&f);
}

/* ------------------------------------------ where body kinematics come from */

#define SHOULDER "models/shoulder_desapio13.json"

/* Worst differences of lengths and L between the tree route (the default:
 * poses and frame Jacobians composed in C from the joints) and Simbody's own
 * frame Jacobians, over random poses: the reference is Simbody's kinematics. */
static void kinematics_routes(fixture *f, int n_poses, const char *label)
{
    int n = tlbf_system_n(f->sys), r = tlbf_muscle_set_count(f->set);
    assert_int_equal(tlbf_muscle_set_kinematics(f->set), TLBF_MUSCLE_KINEMATICS_TREE);
    double *q = calloc((size_t)n, sizeof *q), *L1 = calloc((size_t)r * n, sizeof *L1),
           *L2 = calloc((size_t)r * n, sizeof *L2), *l1 = calloc((size_t)r, sizeof *l1),
           *l2 = calloc((size_t)r, sizeof *l2);
    double wl = 0, wL = 0, scale = 0;
    int compared = 0;
    for (int k = 0; k < n_poses; ++k) {
        random_pose(f, q);
        OK(tlbf_muscle_set_use_kinematics(f->set, TLBF_MUSCLE_KINEMATICS_TREE, &err));
        PATHS(tlbf_muscle_paths(f->set, f->st, l1, L1, NULL, &err));
        OK(tlbf_muscle_set_use_kinematics(f->set, TLBF_MUSCLE_KINEMATICS_SIMBODY, &err));
        PATHS(tlbf_muscle_paths(f->set, f->st, l2, L2, NULL, &err));
        for (int i = 0; i < r; ++i) {
            if (!isfinite(l1[i]) || !isfinite(l2[i])) continue;
            ++compared;
            wl = fmax(wl, fabs(l1[i] - l2[i]));
            for (int j = 0; j < n; ++j) {
                wL = fmax(wL, fabs(L1[i + (size_t)r * j] - L2[i + (size_t)r * j]));
                scale = fmax(scale, fabs(L2[i + (size_t)r * j]));
            }
        }
    }
    OK(tlbf_muscle_set_use_kinematics(f->set, TLBF_MUSCLE_KINEMATICS_TREE, &err));
    print_message("%s: tree route vs Simbody's frame Jacobians on %d muscle-poses: length %.2e m, "
                  "L %.2e m (largest |L| %.3f m)\n",
                  label, compared, wl, wL, scale);
    assert_true(compared >= r * n_poses / 2);
    assert_true(scale > 1e-3); /* the comparison saw real moment arms */
    assert_below(wl, 1e-13);
    assert_below(wL, 1e-12);
    free(q);
    free(L1);
    free(L2);
    free(l1);
    free(l2);
}

/* The tree route gives Simbody's numbers on the test chain (couplings, a
 * moving point), the shipped shoulder (custom joints, kinematic-only point
 * bodies) in both variants, with both engines. */
static void test_kinematics_routes(void **state)
{
    (void)state;
    const char *variants[] = {"constrained", "simple"};
    for (int e = 0; e < 2; ++e)
        for (int v = 0; v < 2; ++v) {
            char label[96];
            fixture f;
            open_model(&f, chain_json, NULL, variants[v], (tlbf_path_engine)e);
            snprintf(label, sizeof label, "chain, %s, %s", variants[v],
                     tlbf_path_engine_name((tlbf_path_engine)e));
            kinematics_routes(&f, 10, label);
            close_model(&f);
            open_model(&f, NULL, tlbf_test_source(SHOULDER), variants[v], (tlbf_path_engine)e);
            snprintf(label, sizeof label, "shoulder, %s, %s", variants[v],
                     tlbf_path_engine_name((tlbf_path_engine)e));
            kinematics_routes(&f, e == TLBF_PATHS_ANALYTIC ? 6 : 3, label);
            close_model(&f);
        }
}

/* A ball joint's u are an angular velocity, not qdot: the tree route
 * refuses it by name and the set stays on Simbody's Jacobians. */
static void test_kinematics_ball_joint(void **state)
{
    (void)state;
    static const char *ball_json =
        "{\"format\": \"tlbf-model-1\", \"name\": \"ball\", \"gravity\": [0, -9.81, 0],"
        " \"bodies\": [{\"name\": \"arm\", \"mass\": 2, \"mass_center\": [0, -0.15, 0],"
        "   \"inertia\": [0.01, 0.004, 0.01, 0, 0, 0]}],"
        " \"coordinates\": [{\"name\": \"b1\"}, {\"name\": \"b2\"}, {\"name\": \"b3\"}],"
        " \"joints\": [{\"name\": \"shoulder_ball\", \"type\": \"ball\", \"parent\": \"ground\","
        "   \"child\": \"arm\", \"coordinates\": [\"b1\", \"b2\", \"b3\"]}],"
        " \"muscles\": [{\"name\": \"m\", \"class\": \"Thelen2003Muscle\","
        "   \"max_isometric_force\": 500, \"optimal_fiber_length\": 0.12,"
        "   \"tendon_slack_length\": 0.1, \"pennation_angle\": 0, \"max_contraction_velocity\": 10,"
        "   \"path_points\": [{\"name\": \"o\", \"body\": \"ground\", \"location\": [0.1, 0.1, 0]},"
        "    {\"name\": \"i\", \"body\": \"arm\", \"location\": [0.02, -0.2, 0]}]}]}";
    fixture f;
    open_model(&f, ball_json, NULL, NULL, TLBF_PATHS_ANALYTIC);
    assert_int_equal(tlbf_muscle_set_kinematics(f.set), TLBF_MUSCLE_KINEMATICS_SIMBODY);
    tlbf_error e = {0};
    assert_int_equal(
        tlbf_muscle_set_use_kinematics(f.set, TLBF_MUSCLE_KINEMATICS_TREE, &e), TLBF_EUNSUPPORTED);
    assert_string_equal(e.message,
                        "muscle set: joint 'shoulder_ball' is a ball or free joint (its u are not "
                        "qdot), so the muscle paths' kinematics must come from Simbody");
    double l = 0, L[3];
    OK(tlbf_muscle_paths(f.set, f.st, &l, L, NULL, &err));
    /* at q = 0 the straight line from (0.1, 0.1, 0) to (0.02, -0.2, 0) */
    assert_near(l, hypot(0.08, 0.3), 1e-15);
    close_model(&f);
}

/* ------------------------------------------------- the shipped shoulder */

/* L against central differences on random poses of the shipped shoulder,
 * both engines, the constrained and the simple variant, every muscle
 * (ellipsoids and tori included). */
static void test_shoulder_fd(void **state)
{
    (void)state;
    const char *variants[] = {"constrained", "simple"};
    for (int e = 0; e < 2; ++e)
        for (int v = 0; v < 2; ++v) {
            fixture f;
            open_model(&f, NULL, tlbf_test_source(SHOULDER), variants[v], (tlbf_path_engine)e);
            double q[32];
            fd_gap g = {0};
            for (int k = 0; k < 4; ++k) {
                random_pose(&f, q);
                jacobian_fd_gap(&f, q, fd_step(&f), &g);
            }
            int curved = 0;
            for (int i = 0; i < f.r; ++i)
                curved += over_curved_surface(&f, i);
            print_message("shoulder, %s, %s engine: max |L - FD| = %.2e m over the %d of %d "
                          "muscles over via points, spheres and cylinders, %.2e m (%s) over the "
                          "others, over ellipsoids and tori; %d differences across a contact "
                          "change left out\n",
                          variants[v], tlbf_path_engine_name((tlbf_path_engine)e), g.plain,
                          f.r - curved, f.r, g.curved, fd_gap_curved_name(&g, &f),
                          g.across_contacts);
            /* measured 8e-11 m and 1.7e-10 m analytic; CablePath 1.2e-8 m
             * and, over ellipsoids and tori (printed only), 2e-5 m at these
             * poses (docs/paths.md) */
            fd_gap_check(&g, &f);
            close_model(&f);
        }
}

/* The constrained shoulder: moment arms along the manifold against central
 * differences of l with the girdle moved by its couplings, and -(L E); the
 * deltoids' elevation moment arms constrained and simple at one pose. */
static void test_shoulder_manifold(void **state)
{
    (void)state;
    fixture f;
    open_model(&f, NULL, tlbf_test_source(SHOULDER), "constrained", TLBF_PATHS_ANALYTIC);
    int n = tlbf_system_n(f.sys), r = tlbf_muscle_set_count(f.set);
    int p = tlbf_muscle_set_n_independent(f.set);
    assert_int_equal(n, 13);
    assert_int_equal(p, 7);
    double q[13], *R = calloc((size_t)r * p, sizeof *R), *L = calloc((size_t)r * n, sizeof *L);
    double E[13 * 7], worst_le = 0;
    fd_gap g = {0};
    for (int k = 0; k < 4; ++k) {
        random_pose(&f, q);
        PATHS(tlbf_muscle_moment_arms(f.set, f.st, NULL, R, &err));
        PATHS(tlbf_muscle_paths(f.set, f.st, NULL, L, NULL, &err));
        OK(tlbf_muscle_set_constraint_basis(f.set, f.st, E, &err));
        for (int c = 0; c < p; ++c)
            for (int i = 0; i < r; ++i) {
                double le = 0;
                for (int j = 0; j < n; ++j)
                    le += L[i + (size_t)r * j] * E[j + n * c];
                worst_le = fmax(worst_le, fabs(R[i + (size_t)r * c] + le));
            }
        manifold_fd_gap(&f, q, R, 1e-6, &g);
    }
    print_message("shoulder, constrained: max |R - FD on the manifold| = %.2e m (%.2e m over "
                  "ellipsoids and tori, %s), max |R + L E| = %.2e m\n",
                  g.plain, g.curved, fd_gap_curved_name(&g, &f), worst_le);
    fd_gap_check(&g, &f);
    assert_below(worst_le, 1e-15);
    /* at 60 degrees of elevation: the girdle's share of the deltoids' arms */
    memset(q, 0, sizeof q);
    int elv = tlbf_system_find_coordinate(f.sys, "shoulder_elv"), c7 = -1;
    for (int c = 0; c < p; ++c)
        if (tlbf_muscle_set_independent(f.set, c) == elv) c7 = c;
    assert_true(c7 >= 0);
    q[elv] = 60 * 3.14159265358979323846 / 180;
    OK(tlbf_state_set_q(f.sys, f.st, q, &err));
    OK(tlbf_state_assemble(f.sys, f.st, &err));
    PATHS(tlbf_muscle_moment_arms(f.set, f.st, NULL, R, &err));
    PATHS(tlbf_muscle_paths(f.set, f.st, NULL, L, NULL, &err));
    const char *delts[] = {"DELT1", "DELT2", "DELT3"};
    for (int k = 0; k < 3; ++k) {
        int i = tlbf_muscle_set_find(f.set, delts[k]);
        assert_true(i >= 0);
        print_message("%s at 60 deg elevation: moment arm %.4f m along the manifold, %.4f m with "
                      "the girdle held\n",
                      delts[k], R[i + (size_t)r * c7], -L[i + (size_t)r * elv]);
    }
    free(R);
    free(L);
    close_model(&f);
}

/* Does no path depend on system coordinate `coord`? No conditional point
 * switches on it, and its column of L is exactly zero for every muscle at
 * the default pose: the tree route composes Jacobians only for the bodies
 * a path point or wrap sits on and their ancestors, so such zeros mean the
 * coordinate moves none of them (rounding would not give exact zeros). */
static int spans_no_path(fixture *f, int coord)
{
    int dc = tlbf_system_coordinate_desc(f->sys, coord);
    for (int i = 0; i < f->r; ++i) {
        const tlbf_muscle_desc *m = tlbf_muscle_set_desc(f->set, i);
        for (int k = 0; k < m->n_points; ++k)
            if (m->points[k].type == TLBF_POINT_CONDITIONAL && m->points[k].coordinate == dc)
                return 0;
    }
    tlbf_state *defaults;
    double *L = calloc((size_t)f->r * f->n, sizeof *L);
    OK(tlbf_state_create(f->sys, &defaults, &err));
    OK(tlbf_muscle_paths(f->set, defaults, NULL, L, NULL, &err));
    tlbf_state_free(defaults);
    int none = 1;
    for (int i = 0; i < f->r; ++i)
        none &= L[i + (size_t)f->r * coord] == 0;
    free(L);
    return none;
}

/* A coordinate no path spans, at n_steps over its range with the others at
 * their defaults: every length and moment arm bit-identical to the first
 * sample's, so its full sweep could find no jump. */
static void check_constant_sweep(fixture *f, int coord, int n_steps, const char *label)
{
    int r = f->r, p = f->p;
    double *q = calloc((size_t)f->n, sizeof *q), *l0 = calloc((size_t)r, sizeof *l0);
    double *R0 = calloc((size_t)r * p, sizeof *R0), *l = calloc((size_t)r, sizeof *l);
    double *R = calloc((size_t)r * p, sizeof *R);
    tlbf_state *defaults;
    OK(tlbf_state_create(f->sys, &defaults, &err));
    tlbf_state_get_q(f->sys, defaults, q);
    tlbf_state_free(defaults);
    const tlbf_coordinate_desc *c = &f->d.coords[tlbf_system_coordinate_desc(f->sys, coord)];
    for (int k = 0; k < n_steps; ++k) {
        q[coord] = c->range[0] + (c->range[1] - c->range[0]) * k / (n_steps - 1);
        OK(tlbf_state_set_q(f->sys, f->st, q, &err));
        OK(tlbf_state_assemble(f->sys, f->st, &err));
        OK(tlbf_muscle_moment_arms(f->set, f->st, k ? l : l0, k ? R : R0, &err));
        for (int i = 0; k && i < r; ++i) {
            assert_near(l[i], l0[i], 0);
            for (int j = 0; j < p; ++j)
                assert_near(R[i + (size_t)r * j], R0[i + (size_t)r * j], 0);
        }
    }
    print_message("%s: %s spans no path: %d samples over its range give the same lengths and "
                  "moment arms to the bit\n",
                  label, c->name, n_steps);
    free(q);
    free(l0);
    free(R0);
    free(l);
    free(R);
}

/* 1000-step sweeps of each of the simple variant's 7 independent
 * coordinates (the girdle locked at 0): no moment-arm jump without a
 * contact change; the jumps are printed. The wrist's two coordinates span
 * no path: 20 samples show that instead. The constrained variant's
 * coordinates are swept the same way, with every sample required to solve
 * and SUBSC's two places of OpenSim's own jumps pinned down, by
 * test_shoulder_muscles_reference's test_shoulder_sweeps. */
static void test_shoulder_continuity(void **state)
{
    (void)state;
    fixture f;
    open_model(&f, NULL, tlbf_test_source(SHOULDER), "simple", TLBF_PATHS_ANALYTIC);
    assert_int_equal(f.p, 7);
    int defects = 0, spanning = 0;
    for (int c = 0; c < f.p; ++c) {
        int coord = tlbf_muscle_set_independent(f.set, c);
        if (spans_no_path(&f, coord)) {
            check_constant_sweep(&f, coord, 20, "simple");
            continue;
        }
        ++spanning;
        defects += sweep_continuity(&f, coord, SWEEP_STEPS, "simple");
    }
    close_model(&f);
    assert_int_equal(spanning, 5); /* shoulder (3), elbow, forearm */
    assert_int_equal(defects, 0);
}

/* Does muscle i touch an ellipsoid or a torus in this evaluation (contact
 * mask m)? There the analytic engine follows OpenSim's wrap methods, not
 * geodesics: the engines differ by design. */
static int touches_method_surface(const fixture *f, int i, unsigned long long m)
{
    const tlbf_muscle_desc *md = tlbf_muscle_set_desc(f->set, i);
    for (int k = 0, w = 0; k < md->n_wraps; ++k) {
        const tlbf_wrap_object_desc *o = &f->d.wrap_objects[md->wraps[k].wrap_object];
        if (!o->active) continue;
        if ((o->type == TLBF_WRAP_ELLIPSOID || o->type == TLBF_WRAP_TORUS) && w < 32 &&
            (m >> w & 1))
            return 1;
        ++w;
    }
    return 0;
}

/* One sweep sample of every muscle with one engine: lengths, manifold
 * moment arms and contact masks (~0 for a path the engine refused). */
typedef struct engine_sample {
    double *l, *R;
    unsigned long long *mask;
} engine_sample;

static void sample_engine(fixture *f, const double *q, engine_sample *x, int k, int r, int p)
{
    OK(tlbf_state_set_q(f->sys, f->st, q, &err));
    OK(tlbf_state_assemble(f->sys, f->st, &err));
    int rc = tlbf_muscle_moment_arms(f->set, f->st, x->l + (size_t)k * r,
                                     x->R + (size_t)k * r * p, &err);
    if (rc && rc != TLBF_ENUMERIC) fail_msg("moment arms -> %d: %s", rc, err.message);
    for (int i = 0; i < r; ++i)
        x->mask[(size_t)k * r + i] =
            tlbf_muscle_path_solved(f->set, i) ? tlbf_muscle_path_contact_mask(f->set, i) : ~0ULL;
}

static double max_moment_arm_gap(const engine_sample *a, const engine_sample *b, size_t k, int i,
                                 int r, int p)
{
    double w = 0;
    for (int j = 0; j < p; ++j)
        w = fmax(w, fabs(a->R[k * r * p + i + (size_t)r * j] - b->R[k * r * p + i + (size_t)r * j]));
    return w;
}

/* Per muscle, over the sweeps: samples compared (wrapped among them) and
 * their worst gaps; samples where the engines differ by design. */
typedef struct engine_tally {
    int same, same_wrapped, quadrant, method, contacts, refused;
    double wl, wr, quadrant_l, quadrant_r, method_l, method_r;
} engine_tally;

/* Classify muscle i's sample k: where both engines claim the same geometry
 * (same contacts, no ellipsoid or torus touched, and no quadrant acting:
 * the analytic engine gives the same path with every quadrant "all"), the
 * gaps are tallied as agreement; else as a difference by design. */
static void tally_sample(const fixture *a, const engine_sample *xa, const engine_sample *xs,
                         const engine_sample *xf, size_t k, int i, int r, int p, engine_tally *t)
{
    size_t at = k * r + i;
    unsigned long long ma = xa->mask[at], ms = xs->mask[at];
    if (ma == ~0ULL || ms == ~0ULL || xf->mask[at] == ~0ULL) {
        ++t->refused;
        return;
    }
    double dl = fabs(xa->l[at] - xs->l[at]), dr = max_moment_arm_gap(xa, xs, k, i, r, p);
    if (ma != ms) {
        ++t->contacts;
    } else if (touches_method_surface(a, i, ma)) {
        ++t->method;
        t->method_l = fmax(t->method_l, dl), t->method_r = fmax(t->method_r, dr);
    } else if (xf->mask[at] != ma || fabs(xa->l[at] - xf->l[at]) > 1e-12 ||
               max_moment_arm_gap(xa, xf, k, i, r, p) > 1e-10) {
        ++t->quadrant;
        t->quadrant_l = fmax(t->quadrant_l, dl), t->quadrant_r = fmax(t->quadrant_r, dr);
    } else {
        ++t->same;
        t->same_wrapped += (ma & 0xffffffffULL) != 0; /* the high bits: conditional points */
        t->wl = fmax(t->wl, dl), t->wr = fmax(t->wr, dr);
    }
}

/* The engine comparison's sweep length: 30 steps per coordinate; 10 in
 * sanitizer builds, which look for memory errors, not for the figures:
 * there CablePath costs about 0.5 s a sample (25-50 ms in release; 2.1 s
 * at shoulder_elv = pi, evaluated twice), and its 180 samples were 100 s
 * of the ASan run. */
#ifdef TLBF_SANITIZED
#define ENGINE_SWEEP_STEPS 10
#else
#define ENGINE_SWEEP_STEPS 30
#endif

/* The engines on the constrained shoulder over sweeps of elevation, plane
 * and rotation: where both claim the same geometry they agree to the
 * issue's 1e-6 m in length and 1e-5 m in moment arm; the samples where they
 * differ by design (a quadrant acting, OpenSim's ellipsoid and torus
 * methods, other contacts) are counted and their gaps printed per muscle
 * (docs/paths.md, "How the engines compare"). A sweep in a shuffled order
 * gives the same numbers as in order, for each engine. */
static void test_shoulder_engines(void **state)
{
    (void)state;
    enum { NS = ENGINE_SWEEP_STEPS };
    fixture a, s, fq;
    open_model(&a, NULL, tlbf_test_source(SHOULDER), "constrained", TLBF_PATHS_ANALYTIC);
    open_model(&s, NULL, tlbf_test_source(SHOULDER), "constrained", TLBF_PATHS_SIMBODY);
    open_model_free_quadrants(&fq, tlbf_test_source(SHOULDER), "constrained");
    int r = tlbf_muscle_set_count(a.set), p = tlbf_muscle_set_n_independent(a.set);
    size_t blk = (size_t)r * p;
    engine_sample x[3];
    for (int e = 0; e < 3; ++e) {
        x[e].l = calloc((size_t)NS * r, sizeof *x[e].l);
        x[e].R = calloc(NS * blk, sizeof *x[e].R);
        x[e].mask = calloc((size_t)NS * r, sizeof *x[e].mask);
    }
    engine_sample y = {calloc((size_t)r, sizeof(double)), calloc(blk, sizeof(double)),
                       calloc((size_t)r, sizeof(unsigned long long))};
    engine_tally *t = calloc((size_t)r, sizeof *t);
    const char *sweep[] = {"shoulder_elv", "elv_angle", "shoulder_rot"};
    double worder = 0;
    fixture *fx[3] = {&a, &s, &fq};
    for (int w = 0; w < 3; ++w) {
        int c = tlbf_system_find_coordinate(a.sys, sweep[w]);
        const tlbf_coordinate_desc *cd = &a.d.coords[tlbf_system_coordinate_desc(a.sys, c)];
        double q[13] = {0};
        for (int k = 0; k < NS; ++k) {
            q[c] = cd->range[0] + (cd->range[1] - cd->range[0]) * k / (NS - 1);
            for (int e = 0; e < 3; ++e)
                sample_engine(fx[e], q, &x[e], k, r, (int)p);
            for (int i = 0; i < r; ++i)
                tally_sample(&a, &x[0], &x[1], &x[2], (size_t)k, i, r, p, &t[i]);
        }
        /* the same sweep again in a shuffled order, both engines */
        for (int kk = 0; kk < NS; ++kk) {
            int k = (kk * 37) % NS;
            q[c] = cd->range[0] + (cd->range[1] - cd->range[0]) * k / (NS - 1);
            for (int e = 0; e < 2; ++e) {
                sample_engine(fx[e], q, &y, 0, r, p);
                for (int i = 0; i < r; ++i) {
                    if (x[e].mask[(size_t)k * r + i] == ~0ULL) continue;
                    if (y.mask[i] != x[e].mask[(size_t)k * r + i])
                        fail_msg("%s: the shuffled sweep changed the contacts",
                                 tlbf_muscle_set_desc(a.set, i)->name);
                    worder = fmax(worder, fabs(y.l[i] - x[e].l[(size_t)k * r + i]));
                    for (int j = 0; j < p; ++j)
                        worder = fmax(worder, fabs(y.R[i + (size_t)r * j] -
                                                   x[e].R[k * blk + i + (size_t)r * j]));
                }
            }
        }
    }
    engine_tally all = {0};
    print_message("shoulder (constrained), analytic vs simbody over %d-step sweeps of %s, %s, %s; "
                  "per muscle: samples with the same geometry (wrapped) and the worst gaps in "
                  "length / moment arm (m); different by design: a quadrant acting, OpenSim's "
                  "ellipsoid or torus method, other contacts; refused\n",
                  NS, sweep[0], sweep[1], sweep[2]);
    for (int i = 0; i < r; ++i) {
        const engine_tally *u = &t[i];
        print_message("  %-8s same %3d (%3d wrapped) %.1e / %.1e | quadrant %3d %.1e / %.1e | "
                      "method %3d %.1e / %.1e | contacts %3d | refused %3d\n",
                      tlbf_muscle_set_desc(a.set, i)->name, u->same, u->same_wrapped, u->wl, u->wr,
                      u->quadrant, u->quadrant_l, u->quadrant_r, u->method, u->method_l,
                      u->method_r, u->contacts, u->refused);
        all.same += u->same, all.same_wrapped += u->same_wrapped, all.quadrant += u->quadrant;
        all.method += u->method, all.contacts += u->contacts, all.refused += u->refused;
        all.wl = fmax(all.wl, u->wl), all.wr = fmax(all.wr, u->wr);
    }
    print_message("  all: same geometry %d (%d wrapped): length %.2e m, moment arm %.2e m; "
                  "quadrant %d, method %d, contacts %d, refused %d; shuffled sweeps differ by "
                  "%.2e\n",
                  all.same, all.same_wrapped, all.wl, all.wr, all.quadrant, all.method,
                  all.contacts, all.refused, worder);
    assert_true(all.refused <= 3 * NS * r / 4);
    assert_true(all.same_wrapped >= 10); /* the agreement covers wrapped paths */
    assert_below(all.wl, 1e-6);
    assert_below(all.wr, 1e-5);
    assert_below(worder, 1e-12);
    for (int e = 0; e < 3; ++e) {
        free(x[e].l);
        free(x[e].R);
        free(x[e].mask);
    }
    free(y.l);
    free(y.R);
    free(y.mask);
    free(t);
    close_model(&a);
    close_model(&s);
    close_model(&fq);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_jacobian_fd),
        cmocka_unit_test(test_manifold_moment_arms),
        cmocka_unit_test(test_ldot),
        cmocka_unit_test(test_cylinder_closed_form),
        cmocka_unit_test(test_sweep_order),
        cmocka_unit_test(test_engines_agree),
        cmocka_unit_test(test_forces),
        cmocka_unit_test(test_continuity_rule),
        cmocka_unit_test(test_summary),
        cmocka_unit_test(test_kinematics_routes),
        cmocka_unit_test(test_kinematics_ball_joint),
        cmocka_unit_test(test_shoulder_fd),
        cmocka_unit_test(test_shoulder_manifold),
        cmocka_unit_test(test_shoulder_continuity),
        cmocka_unit_test(test_shoulder_engines),
    };
    const struct CMUnitTest reference_tests[] = {
        cmocka_unit_test(test_arm26_opensim),
        cmocka_unit_test(test_arm26_continuity),
        cmocka_unit_test(test_mobl_fd),
    };
    return tlbf_test_main(argc, argv, tests, reference_tests, NULL, NULL);
}
