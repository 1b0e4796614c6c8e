/* tlbf_system.h - a model description compiled into a Simbody system.
 *
 * The system's generalized coordinates are the model's unlocked coordinates,
 * in the order of the description (for the shipped shoulder: the chapter's
 * q1..q13). Locked coordinates are compiled out (their joint axes become
 * constants at the default value). Every array below is in this order, and
 * body arguments are description body indices: the system maps both to
 * Simbody's own numbering, which the caller never sees.
 *
 * Like tlbf_simbody.h: an immutable system, mutable states (one per thread).
 * Equations of motion: M udot + b + g - Phi^T lambda = tau (MATH.md sec. 2). */
#ifndef TLBF_SYSTEM_H
#define TLBF_SYSTEM_H

#include "tlbf_base.h"
#include "tlbf_model.h"
#include "tlbf_simbody.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct tlbf_system tlbf_system;
typedef struct tlbf_state tlbf_state;

/* Validate and compile; the system keeps its own copy of the description. */
int tlbf_system_build(const tlbf_model_desc *d, tlbf_system **sys, tlbf_error *err);
void tlbf_system_free(tlbf_system *sys);

const tlbf_model_desc *tlbf_system_desc(const tlbf_system *sys);
const tlbf_sb_model *tlbf_system_sb(const tlbf_system *sys);

int tlbf_system_n(const tlbf_system *sys);      /* generalized coordinates */
int tlbf_system_nc(const tlbf_system *sys);     /* constraint rows m_C */
/* Description index of system coordinate i; system index of a description
 * coordinate (-1 if locked); by name (-1 if unknown or locked). */
int tlbf_system_coordinate_desc(const tlbf_system *sys, int i);
int tlbf_system_coordinate_of_desc(const tlbf_system *sys, int desc_index);
int tlbf_system_find_coordinate(const tlbf_system *sys, const char *name);
const char *tlbf_system_coordinate_name(const tlbf_system *sys, int i);
/* 1 if every joint is conservative under gravity alone (no actuation): all
 * models are; kept for models with springs later. */
int tlbf_system_is_conservative(const tlbf_system *sys);

/* Notes the compiler made (couplings dropped because their dependent is
 * locked, locked independents held constant, kinematic-only bodies). */
const tlbf_notes *tlbf_system_notes(const tlbf_system *sys);
/* 1 if system coordinate i is the dependent of a coupling. */
int tlbf_system_coordinate_is_dependent(const tlbf_system *sys, int i);
/* Description coupling behind constraint row `row` (-1 if out of range). */
int tlbf_system_constraint_coupling(const tlbf_system *sys, int row);
/* Kinematic-only bodies (docs/system.md): massless bodies moved only by
 * couplings (OpenSim's moving muscle points), left out of the dynamics. Their
 * poses, station positions and station/frame Jacobians are available; the
 * Jacobian bias Jdot*u is not (pass NULL). */
int tlbf_system_body_is_kinematic(const tlbf_system *sys, int body);
int tlbf_system_n_kinematic_bodies(const tlbf_system *sys);

/* ---------------------------------------------------------------- states */

/* A state at the description's default coordinate values and speeds, with
 * dependent coordinates set from their couplings. */
int tlbf_state_create(const tlbf_system *sys, tlbf_state **st, tlbf_error *err);
void tlbf_state_free(tlbf_state *st);
int tlbf_state_copy(const tlbf_system *sys, const tlbf_state *src, tlbf_state *dst, tlbf_error *err);

int tlbf_state_set_q(const tlbf_system *sys, tlbf_state *st, const double *q, tlbf_error *err);
int tlbf_state_set_u(const tlbf_system *sys, tlbf_state *st, const double *u, tlbf_error *err);
int tlbf_state_set_time(const tlbf_system *sys, tlbf_state *st, double t, tlbf_error *err);
void tlbf_state_get_q(const tlbf_system *sys, const tlbf_state *st, double *q);
void tlbf_state_get_u(const tlbf_system *sys, const tlbf_state *st, double *u);
double tlbf_state_get_time(const tlbf_system *sys, const tlbf_state *st);

/* Set every dependent coordinate (and speed) from the couplings, keeping the
 * independent ones exactly (Simbody's project() would move them). */
int tlbf_state_assemble(const tlbf_system *sys, tlbf_state *st, tlbf_error *err);

/* A new state holding a copy of src. */
int tlbf_state_clone(const tlbf_system *sys, const tlbf_state *src, tlbf_state **dst,
                     tlbf_error *err);
/* Values and speeds of EVERY description coordinate (desc order, n_coords):
 * system coordinates from the state, locked ones at default_value (speed 0),
 * kinematic-only ones from their couplings. Either output may be NULL. */
int tlbf_state_desc_q(const tlbf_system *sys, tlbf_state *st, double *q_desc, double *u_desc);

/* --------------------------------------------------------------- queries */

int tlbf_mass_matrix(const tlbf_system *sys, tlbf_state *st, double *M, tlbf_error *err);
int tlbf_coriolis(const tlbf_system *sys, tlbf_state *st, double *b, tlbf_error *err);
int tlbf_gravity(const tlbf_system *sys, tlbf_state *st, double *g, tlbf_error *err);
int tlbf_constraint_errors(const tlbf_system *sys, tlbf_state *st, double *phi, tlbf_error *err);
int tlbf_constraint_jacobian(const tlbf_system *sys, tlbf_state *st, double *Phi, tlbf_error *err);
int tlbf_constraint_bias(const tlbf_system *sys, tlbf_state *st, double *Phidot_u, tlbf_error *err);
int tlbf_forward_dynamics(const tlbf_system *sys, tlbf_state *st, const double *tau,
                          double *udot, double *lambda, tlbf_error *err);
int tlbf_inverse_dynamics(const tlbf_system *sys, tlbf_state *st, const double *udot,
                          double *tau, tlbf_error *err);
int tlbf_station_jacobian(const tlbf_system *sys, tlbf_state *st, int body, const double station[3],
                          double *J, double *Jdot_u, tlbf_error *err);
int tlbf_frame_jacobian(const tlbf_system *sys, tlbf_state *st, int body, const double station[3],
                        double *J, double *Jdot_u, tlbf_error *err);
int tlbf_body_pose(const tlbf_system *sys, tlbf_state *st, int body, tlbf_sb_transform *X_GB,
                   tlbf_error *err);
int tlbf_station_position(const tlbf_system *sys, tlbf_state *st, int body, const double station[3],
                          double p[3], tlbf_error *err);
int tlbf_energy(const tlbf_system *sys, tlbf_state *st, double *kinetic, double *potential,
                tlbf_error *err);

/* ----------------------------------------------------------- integration */

/* Applied generalized forces (n, zeroed on entry), evaluated at every
 * dynamics evaluation; `view` is the integrator's current state (realized
 * through Velocity). Non-zero return stops the integration. */
typedef int (*tlbf_force_fn)(void *user, const tlbf_system *sys, tlbf_state *view, double *tau);

typedef struct tlbf_integrator tlbf_integrator;
int tlbf_integrator_create(const tlbf_system *sys, tlbf_state *st,
                           const tlbf_sb_integrator_options *opt, tlbf_force_fn force,
                           void *user, tlbf_integrator **it, tlbf_error *err);
int tlbf_integrator_step_to(tlbf_integrator *it, double t, tlbf_error *err);
void tlbf_integrator_stats(const tlbf_integrator *it, long *steps, long *evaluations);
void tlbf_integrator_free(tlbf_integrator *it);

#ifdef __cplusplus
}
#endif
#endif
