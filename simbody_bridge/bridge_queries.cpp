/* bridge_queries.cpp - the dynamics queries on a state: M, b, g, phi, Phi,
 * Phidot u, forward and inverse dynamics, qdot, station and frame Jacobians
 * with their bias, poses, station kinematics, energy (docs/math.md sec. 2;
 * signs and stages: docs/bridge.md). */
#include "bridge_internal.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

using namespace tlbf_bridge;

/* ===================================================== dynamics queries */

extern "C" int tlbf_sb_mass_matrix(const tlbf_sb_model *m, tlbf_sb_state *s, double *M,
                                   tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    int rc = check_query(m, s, M, "tlbf_sb_mass_matrix", err);
    if (rc) return rc;
    realize(m, s, Stage::Position);
    m->matter.calcM(s->st(), s->mat);
    copy_out(s->mat, M);
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_mass_matrix", "computing the mass matrix")
}

extern "C" int tlbf_sb_coriolis(const tlbf_sb_model *m, tlbf_sb_state *s, double *b,
                                tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    int rc = check_query(m, s, b, "tlbf_sb_coriolis", err);
    if (rc) return rc;
    realize(m, s, Stage::Velocity);
    m->matter.calcResidualForceIgnoringConstraints(s->st(), Vector(), Vector_<SpatialVec>(),
                                                   Vector(), s->vec);
    copy_out(s->vec, m->nu, b);
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_coriolis", "computing the Coriolis/centrifugal forces")
}

extern "C" int tlbf_sb_gravity(const tlbf_sb_model *m, tlbf_sb_state *s, double *g, tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    int rc = check_query(m, s, g, "tlbf_sb_gravity", err);
    if (rc) return rc;
    realize(m, s, Stage::Position);
    m->fg->gravityForces(s->st(), s->bodyF);
    m->matter.multiplyBySystemJacobianTranspose(s->st(), s->bodyF, s->vec);
    for (int i = 0; i < m->nu; ++i)
        g[i] = -s->vec[i];
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_gravity", "computing the gravity forces")
}

extern "C" int tlbf_sb_constraint_errors(const tlbf_sb_model *m, tlbf_sb_state *s, double *phi,
                                         tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    int rc = check_model_state(m, s, "tlbf_sb_constraint_errors", err);
    if (rc) return rc;
    if (m->nc && !phi) return fail(err, TLBF_EINVAL, "tlbf_sb_constraint_errors: NULL output");
    realize(m, s, Stage::Position);
    copy_out(s->st().getQErr(), m->nc, phi);
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_constraint_errors", "computing the coupling errors")
}

extern "C" int tlbf_sb_constraint_jacobian(const tlbf_sb_model *m, tlbf_sb_state *s, double *Phi,
                                           tlbf_error *err)
{
    TLBF_SB_TRY
    int rc = check_model_state(m, s, "tlbf_sb_constraint_jacobian", err);
    if (rc) return rc;
    if (m->nc == 0) return TLBF_OK;
    if (!Phi) return fail(err, TLBF_EINVAL, "tlbf_sb_constraint_jacobian: NULL output");
    if (m->analytic_phi) {
        /* phi_r = q_d - f_r(q_ind) and u == qdot on every coupled
         * coordinate, so Phi = d phi/dq: a unit entry and -grad f per row
         * (equal to Simbody's calcG, which costs O(nc nu) operator calls:
         * 13 us of the 19 us of the query on the 13-coordinate chain). */
        const Vector &Q = s->st().getQ();
        std::fill(Phi, Phi + (size_t)m->nc * (size_t)m->nu, 0.0);
        double x[6];
        for (int r = 0; r < m->nc; ++r) {
            const CouplingRec &c = m->coup[(size_t)r];
            const int n = (int)c.indep.size();
            for (int k = 0; k < n; ++k)
                x[k] = Q[m->qmap[(size_t)c.indep[(size_t)k]]];
            Phi[r + (size_t)m->nc * (size_t)c.dep] += 1.0;
            for (int k = 0; k < n; ++k)
                Phi[r + (size_t)m->nc * (size_t)c.indep[(size_t)k]] -=
                    tlbf_function_derivative(c.fn.get(), x, 1, &k);
        }
        return TLBF_OK;
    }
    const QuietConsole quiet;
    realize(m, s, Stage::Velocity);
    m->matter.calcG(s->st(), s->mat);
    copy_out(s->mat, Phi);
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_constraint_jacobian", "computing the constraint Jacobian")
}

extern "C" int tlbf_sb_constraint_bias(const tlbf_sb_model *m, tlbf_sb_state *s, double *Phidot_u,
                                       tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    int rc = check_model_state(m, s, "tlbf_sb_constraint_bias", err);
    if (rc) return rc;
    if (m->nc == 0) return TLBF_OK;
    if (!Phidot_u) return fail(err, TLBF_EINVAL, "tlbf_sb_constraint_bias: NULL output");
    realize(m, s, Stage::Velocity);
    /* Simbody: paerr = G udot + bias, i.e. bias = Phidot u. */
    m->matter.calcBiasForAccelerationConstraints(s->st(), s->vec3);
    copy_out(s->vec3, m->nc, Phidot_u);
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_constraint_bias", "computing the constraint bias")
}

extern "C" int tlbf_sb_forward_dynamics(const tlbf_sb_model *m, tlbf_sb_state *s, const double *tau,
                                        double *udot, double *lambda, tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    int rc = check_writable(m, s, "tlbf_sb_forward_dynamics", err);
    if (rc) return rc;
    if (tau) {
        for (int i = 0; i < m->nu; ++i) {
            if (!std::isfinite(tau[i]))
                return fail(err, TLBF_ENUMERIC, "tlbf_sb_forward_dynamics: tau[%d] is %g", i,
                            tau[i]);
            s->vec[i] = tau[i];
        }
        m->fg->setApplied(s->own, tau, m->nu);
        s->applied_set = true;
    } else if (s->applied_set) {
        m->fg->setApplied(s->own, nullptr, m->nu);
        s->applied_set = false;
    }
    m->sys.realize(s->own, Stage::Acceleration);
    const Vector &ud = s->own.getUDot();
    for (int i = 0; i < m->nu; ++i)
        if (!std::isfinite(ud[i]))
            return fail(err, TLBF_ENUMERIC,
                        "tlbf_sb_forward_dynamics: udot[%d] is %g (singular mass matrix: a "
                        "massless body on a moving joint?)",
                        i, ud[i]);
    if (udot) copy_out(ud, m->nu, udot);
    if (lambda && m->nc) {
        const Vector &L = m->matter.getConstraintMultipliers(s->own);
        for (int i = 0; i < m->nc; ++i)
            lambda[i] = -L[i]; /* Phi^T lambda = -G^T lambda_simbody */
    }
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_forward_dynamics", "computing the accelerations (forward dynamics)")
}

extern "C" int tlbf_sb_inverse_dynamics(const tlbf_sb_model *m, tlbf_sb_state *s,
                                        const double *udot, double *tau, tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    int rc = check_model_state(m, s, "tlbf_sb_inverse_dynamics", err);
    if (rc) return rc;
    if (!udot || !tau) return fail(err, TLBF_EINVAL, "tlbf_sb_inverse_dynamics: NULL argument");
    for (int i = 0; i < m->nu; ++i) {
        if (!std::isfinite(udot[i]))
            return fail(err, TLBF_ENUMERIC, "tlbf_sb_inverse_dynamics: udot[%d] is %g", i, udot[i]);
        s->vec2[i] = udot[i];
    }
    realize(m, s, Stage::Velocity);
    /* residual = M udot + b - J^T F_gravity = M udot + b + g */
    m->fg->gravityForces(s->st(), s->bodyF);
    m->matter.calcResidualForceIgnoringConstraints(s->st(), Vector(), s->bodyF, s->vec2, s->vec);
    copy_out(s->vec, m->nu, tau);
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_inverse_dynamics", "computing the generalized forces (inverse dynamics)")
}

namespace
{
int station_args(const tlbf_sb_model *m, tlbf_sb_state *s, int body, const double *station,
                 const char *where, tlbf_error *err)
{
    int rc = check_model_state(m, s, where, err);
    if (rc || (rc = check_body(m, body, where, err))) return rc;
    if (!station) return fail(err, TLBF_EINVAL, "%s: NULL station", where);
    if (!finite3(station))
        return fail(err, TLBF_ENUMERIC, "%s: station (%g, %g, %g) on body '%s' is not finite",
                    where, station[0], station[1], station[2], m->names[(size_t)body].c_str());
    return TLBF_OK;
}
} // namespace

extern "C" int tlbf_sb_qdot(const tlbf_sb_model *m, tlbf_sb_state *s, const double *u, double *qdot,
                            tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    int rc = check_query(m, s, qdot, "tlbf_sb_qdot", err);
    if (rc) return rc;
    realize(m, s, Stage::Position);
    if (u) {
        for (int i = 0; i < m->nu; ++i) {
            if (!std::isfinite(u[i]))
                return fail(err, TLBF_ENUMERIC, "tlbf_sb_qdot: u[%d] is %g", i, u[i]);
            s->vec2[i] = u[i];
        }
    } else {
        s->vec2 = s->st().getU();
    }
    m->matter.multiplyByN(s->st(), false, s->vec2, s->qvec);
    for (int i = 0; i < m->nq; ++i)
        qdot[i] = s->qvec[m->qmap[(size_t)i]];
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_qdot", "computing qdot from u")
}

extern "C" int tlbf_sb_station_jacobian(const tlbf_sb_model *m, tlbf_sb_state *s, int body,
                                        const double station[3], double *J, double *Jdot_u,
                                        tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    int rc = station_args(m, s, body, station, "tlbf_sb_station_jacobian", err);
    if (rc) return rc;
    const Vec3 p(station[0], station[1], station[2]);
    const MobilizedBodyIndex mb(body);
    if (J) {
        realize(m, s, Stage::Position);
        m->matter.calcStationJacobian(s->st(), mb, p, s->mat);
        copy_out(s->mat, J);
    }
    if (Jdot_u) {
        realize(m, s, Stage::Velocity);
        const Vec3 a = m->matter.calcBiasForStationJacobian(s->st(), mb, p);
        for (int i = 0; i < 3; ++i)
            Jdot_u[i] = a[i];
    }
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_station_jacobian",
                  "computing the Jacobian of a station on " + body_label(m, body))
}

extern "C" int tlbf_sb_frame_jacobian(const tlbf_sb_model *m, tlbf_sb_state *s, int body,
                                      const double station[3], double *J, double *Jdot_u,
                                      tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    int rc = station_args(m, s, body, station, "tlbf_sb_frame_jacobian", err);
    if (rc) return rc;
    const Vec3 p(station[0], station[1], station[2]);
    const MobilizedBodyIndex mb(body);
    if (J) {
        realize(m, s, Stage::Position);
        m->matter.calcFrameJacobian(s->st(), mb, p, s->mat);
        copy_out(s->mat, J);
    }
    if (Jdot_u) {
        realize(m, s, Stage::Velocity);
        const SpatialVec a = m->matter.calcBiasForFrameJacobian(s->st(), mb, p);
        for (int i = 0; i < 3; ++i) {
            Jdot_u[i] = a[0][i];
            Jdot_u[3 + i] = a[1][i];
        }
    }
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_frame_jacobian",
                  "computing the frame Jacobian on " + body_label(m, body))
}

extern "C" int tlbf_sb_body_pose(const tlbf_sb_model *m, tlbf_sb_state *s, int body,
                                 tlbf_sb_transform *X_GB, tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    int rc = check_model_state(m, s, "tlbf_sb_body_pose", err);
    if (rc || (rc = check_body(m, body, "tlbf_sb_body_pose", err))) return rc;
    if (!X_GB) return fail(err, TLBF_EINVAL, "tlbf_sb_body_pose: NULL output");
    realize(m, s, Stage::Position);
    const Transform &X =
        m->matter.getMobilizedBody(MobilizedBodyIndex(body)).getBodyTransform(s->st());
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j)
            X_GB->R[i + 3 * j] = X.R()[i][j];
        X_GB->p[i] = X.p()[i];
    }
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_body_pose", "computing the pose of " + body_label(m, body))
}

extern "C" int tlbf_sb_station_position(const tlbf_sb_model *m, tlbf_sb_state *s, int body,
                                        const double station[3], double p[3], tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    int rc = station_args(m, s, body, station, "tlbf_sb_station_position", err);
    if (rc) return rc;
    if (!p) return fail(err, TLBF_EINVAL, "tlbf_sb_station_position: NULL output");
    realize(m, s, Stage::Position);
    const Vec3 r =
        m->matter.getMobilizedBody(MobilizedBodyIndex(body))
            .findStationLocationInGround(s->st(), Vec3(station[0], station[1], station[2]));
    for (int i = 0; i < 3; ++i)
        p[i] = r[i];
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_station_position",
                  "computing a station position on " + body_label(m, body))
}

extern "C" int tlbf_sb_station_velocity(const tlbf_sb_model *m, tlbf_sb_state *s, int body,
                                        const double station[3], double v[3], tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    int rc = station_args(m, s, body, station, "tlbf_sb_station_velocity", err);
    if (rc) return rc;
    if (!v) return fail(err, TLBF_EINVAL, "tlbf_sb_station_velocity: NULL output");
    realize(m, s, Stage::Velocity);
    const Vec3 r =
        m->matter.getMobilizedBody(MobilizedBodyIndex(body))
            .findStationVelocityInGround(s->st(), Vec3(station[0], station[1], station[2]));
    for (int i = 0; i < 3; ++i)
        v[i] = r[i];
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_station_velocity",
                  "computing a station velocity on " + body_label(m, body))
}

extern "C" int tlbf_sb_energy(const tlbf_sb_model *m, tlbf_sb_state *s, double *kinetic,
                              double *potential, tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    int rc = check_model_state(m, s, "tlbf_sb_energy", err);
    if (rc) return rc;
    if (kinetic) {
        realize(m, s, Stage::Velocity);
        *kinetic = m->matter.calcKineticEnergy(s->st());
    }
    if (potential) {
        realize(m, s, Stage::Position);
        *potential = m->fg->potential(s->st());
    }
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_energy", "computing the energy")
}

extern "C" int tlbf_sb_realize_acceleration(const tlbf_sb_model *m, tlbf_sb_state *s,
                                            tlbf_error *err)
{
    TLBF_SB_TRY_QUIET
    int rc = check_writable(m, s, "tlbf_sb_realize_acceleration", err);
    if (rc) return rc;
    if (s->applied_set) {
        m->fg->setApplied(s->own, nullptr, m->nu);
        s->applied_set = false;
    }
    m->sys.realize(s->own, Stage::Acceleration);
    return TLBF_OK;
    TLBF_SB_CATCH("tlbf_sb_realize_acceleration", "computing the accelerations")
}
