/* bridge_state.cpp - states: creation, copies, q/u/t, and the projection of
 * the couplings onto the dependent coordinates. */
#include "bridge_internal.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

using namespace tlbf_bridge;

/* ============================================================== states */

void tlbf_bridge::init_state(const tlbf_sb_model *m, tlbf_sb_state *s)
{
    s->cur = &s->own;
    s->mat.resize(std::max(m->nu, 6), std::max(m->nu, 6));
    s->vec.resize(m->nu);
    s->vec2.resize(m->nu);
    s->vec3.resize(std::max(m->nu, m->nc));
    s->bodyF.resize(m->nb);
    s->qvec.resize(m->defaultState.getNQ());
}

extern "C" int tlbf_sb_state_create(const tlbf_sb_model *m, tlbf_sb_state **s, tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    if (!m || !s) return fail(err, TLBF_EINVAL, "tlbf_sb_state_create: NULL argument");
    *s = nullptr;
    std::unique_ptr<tlbf_sb_state> ns(new tlbf_sb_state());
    ns->own = m->defaultState;
    init_state(m, ns.get());
    m->sys.realize(ns->own, Stage::Instance);
    *s = ns.release();
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_state_create", "creating a state")
}

extern "C" int tlbf_sb_state_copy(const tlbf_sb_model *m, const tlbf_sb_state *src,
                                  tlbf_sb_state **dst, tlbf_error *err)
{
    TLBF_SB_TRY
    if (!m || !src || !dst || !src->cur)
        return fail(err, TLBF_EINVAL, "tlbf_sb_state_copy: NULL argument");
    *dst = nullptr;
    std::unique_ptr<tlbf_sb_state> ns(new tlbf_sb_state());
    ns->own = src->st();
    /* a callback's view is the integrator's own state: the copy is not */
    m->fg->attachIntegrator(ns->own, nullptr);
    ns->applied_set = src->view ? false : src->applied_set;
    init_state(m, ns.get());
    *dst = ns.release();
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_state_copy", "copying a state")
}

extern "C" void tlbf_sb_state_free(tlbf_sb_state *s)
{
    try {
        delete s;
    } catch (...) {
    }
}

extern "C" int tlbf_sb_set_q(const tlbf_sb_model *m, tlbf_sb_state *s, const double *q,
                             tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_writable(m, s, "tlbf_sb_set_q", err);
    if (rc || (rc = check_input(q, m->nq, "q", "tlbf_sb_set_q", err))) return rc;
    Vector &Q = s->own.updQ();
    for (int i = 0; i < m->nq; ++i)
        Q[m->qmap[(size_t)i]] = q[i];
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_set_q", "setting q")
}

extern "C" int tlbf_sb_set_u(const tlbf_sb_model *m, tlbf_sb_state *s, const double *u,
                             tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_writable(m, s, "tlbf_sb_set_u", err);
    if (rc || (rc = check_input(u, m->nu, "u", "tlbf_sb_set_u", err))) return rc;
    Vector &U = s->own.updU();
    for (int i = 0; i < m->nu; ++i)
        U[i] = u[i];
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_set_u", "setting u")
}

extern "C" int tlbf_sb_set_time(const tlbf_sb_model *m, tlbf_sb_state *s, double t, tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_writable(m, s, "tlbf_sb_set_time", err);
    if (rc) return rc;
    if (!std::isfinite(t))
        return fail(err, TLBF_ENUMERIC, "tlbf_sb_set_time: t is %g (not finite)", t);
    s->own.updTime() = t;
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_set_time", "setting the time")
}

extern "C" void tlbf_sb_get_q(const tlbf_sb_model *m, const tlbf_sb_state *s, double *q)
{
    if (!m || !s || !s->cur || !q) return;
    try {
        const Vector &Q = s->st().getQ();
        for (int i = 0; i < m->nq; ++i)
            q[i] = Q[m->qmap[(size_t)i]];
    } catch (...) { /* cannot happen for a valid state; never let C see it */
    }
}

extern "C" void tlbf_sb_get_u(const tlbf_sb_model *m, const tlbf_sb_state *s, double *u)
{
    if (!m || !s || !s->cur || !u) return;
    try {
        copy_out(s->st().getU(), m->nu, u);
    } catch (...) {
    }
}

extern "C" double tlbf_sb_get_time(const tlbf_sb_model *m, const tlbf_sb_state *s)
{
    if (!m || !s || !s->cur) return NAN;
    return s->st().getTime();
}

extern "C" int tlbf_sb_project_couplings(const tlbf_sb_model *m, tlbf_sb_state *s, tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    int rc = check_writable(m, s, "tlbf_sb_project_couplings", err);
    if (rc) return rc;
    if (m->nc == 0) return TLBF_OK;
    for (int r = 0; r < m->nc; ++r)
        if (!m->dep_qdot_is_u[(size_t)r])
            return fail(err, TLBF_EUNSUPPORTED,
                        "tlbf_sb_project_couplings: coupling %d's dependent coordinate %d is a "
                        "ball/free joint angle (its u is not its qdot)",
                        r, m->dep_q[(size_t)r]);
    /* Fixed-point (Jacobi) sweeps on the dependent coordinates only:
     * phi_r = q_dep(r) - f_r(q_indep) has unit derivative in q_dep(r), so
     * q_dep -= phi is exact for rows whose independents are not dependents,
     * and converges in (chain depth) sweeps otherwise. Unlike
     * System::project, the independent coordinates never move. */
    Vector e((int)m->nc);
    for (int level = 0; level < 2; ++level) {
        const Stage stage = level == 0 ? Stage::Position : Stage::Velocity;
        int sweep = 0;
        for (; sweep < 100; ++sweep) {
            m->sys.realize(s->own, stage);
            e = level == 0 ? s->own.getQErr() : s->own.getUErr();
            double worst = 0;
            for (int i = 0; i < m->nc; ++i)
                worst = std::max(worst, std::fabs(e[i]));
            if (!std::isfinite(worst))
                return fail(err, TLBF_ENUMERIC, "tlbf_sb_project_couplings: non-finite error");
            if (worst <= 1e-15) break;
            Vector &x = level == 0 ? s->own.updQ() : s->own.updU();
            for (int r = 0; r < m->nc; ++r) {
                const int d = m->dep_q[(size_t)r];
                x[level == 0 ? m->qmap[(size_t)d] : d] -= e[r];
            }
        }
        if (sweep == 100)
            return fail(err, TLBF_EMAXITER,
                        "tlbf_sb_project_couplings: %s errors did not converge (cyclic "
                        "couplings?)",
                        level == 0 ? "position" : "velocity");
    }
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_project_couplings",
                  "projecting the couplings onto the dependent coordinates")
}
