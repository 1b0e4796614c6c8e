/* test_bridge_errors.c - bad input at the bridge's C boundary: every case
 * must return the documented TLBF_E* code with a message naming the body /
 * element, never abort inside Simbody (whose Debian build has assertions
 * compiled in). After each failure the builder must still be usable. */
#include "test_bridge_models.h"
#include "tlbf_test_util.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static const double G[3] = {0, -9.81, 0};
static const double COM[3] = {0, -0.1, 0};
static const double INERTIA[6] = {0.01, 0.01, 0.01, 0, 0, 0};

static tlbf_sb_builder *new_builder(void)
{
    tlbf_sb_builder *b = NULL;
    tlbf_error err = {0};
    assert_int_equal(tlbf_sb_builder_create(G, &b, &err), 0);
    return b;
}

/* Add one body and expect `code` with `needle` in the message. */
static void expect_add(tlbf_sb_builder *b, const char *name, double mass, const double *com,
                       const double *inertia, int parent, const tlbf_sb_joint *j, int code,
                       const char *needle)
{
    tlbf_error err = {0};
    int body = -1, q0 = -1;
    const int rc = tlbf_sb_add_body(b, name, mass, com, inertia, parent, j, &body, &q0, &err);
    print_message("  %-14s -> %d: %s\n", name, rc, err.message);
    assert_int_equal(rc, code);
    assert_int_equal(err.code, code);
    if (needle) assert_non_null(strstr(err.message, needle));
}

static void test_bad_mass_and_inertia(void **state)
{
    (void)state;
    tlbf_sb_builder *b = new_builder();
    tlbf_sb_joint pin = bm_joint(TLBF_SB_PIN, bm_identity(), bm_identity());
    expect_add(b, "nan_mass", NAN, COM, INERTIA, 0, &pin, TLBF_ENUMERIC, "nan_mass");
    expect_add(b, "inf_mass", INFINITY, COM, INERTIA, 0, &pin, TLBF_ENUMERIC, "inf_mass");
    expect_add(b, "neg_mass", -1.0, COM, INERTIA, 0, &pin, TLBF_ENUMERIC, "negative mass");
    const double nan_com[3] = {0, NAN, 0};
    expect_add(b, "nan_com", 1.0, nan_com, INERTIA, 0, &pin, TLBF_ENUMERIC, "mass centre");
    const double neg_I[6] = {-0.01, 0.01, 0.01, 0, 0, 0};
    expect_add(b, "neg_inertia", 1.0, COM, neg_I, 0, &pin, TLBF_ENUMERIC, "neg_inertia");
    const double tri_I[6] = {0.01, 0.01, 0.05, 0, 0, 0}; /* Izz > Ixx + Iyy */
    expect_add(b, "triangle", 1.0, COM, tri_I, 0, &pin, TLBF_ENUMERIC, "triangle");
    const double prod_I[6] = {0.01, 0.01, 0.01, 0.02, 0, 0}; /* |2 Ixy| > Izz */
    expect_add(b, "products", 1.0, COM, prod_I, 0, &pin, TLBF_ENUMERIC, "products");
    const double nan_I[6] = {0.01, 0.01, 0.01, 0, NAN, 0};
    expect_add(b, "nan_inertia", 1.0, COM, nan_I, 0, &pin, TLBF_ENUMERIC, "not finite");
    /* a thin disk rounded in a file (Izz exceeds Ixx + Iyy by 1e-10) is
     * within Simbody's own tolerance: accepted, and Simbody takes it */
    const double disk[6] = {0.005, 0.005, 0.0100000001, 0, 0, 0};
    {
        tlbf_error e2 = {0};
        int bd, fq;
        assert_int_equal(tlbf_sb_add_body(b, "disk", 1.0, COM, disk, 0, &pin, &bd, &fq, &e2), 0);
    }
    /* the builder survived all of that */
    tlbf_error err = {0};
    int body, q0;
    assert_int_equal(tlbf_sb_add_body(b, "good", 1.0, COM, INERTIA, 0, &pin, &body, &q0, &err), 0);
    assert_int_equal(body, 2);
    assert_int_equal(q0, 1);
    tlbf_sb_model *m = NULL;
    assert_int_equal(tlbf_sb_build(b, &m, &err), 0);
    assert_int_equal(tlbf_sb_nbodies(m), 3);
    tlbf_sb_state *s = NULL;
    double udot[2];
    assert_int_equal(tlbf_sb_state_create(m, &s, &err), 0);
    assert_int_equal(tlbf_sb_forward_dynamics(m, s, NULL, udot, NULL, &err), 0);
    assert_true(tlbf_all_finite(udot, 2));
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

static void test_bad_topology_and_joints(void **state)
{
    (void)state;
    tlbf_sb_builder *b = new_builder();
    tlbf_sb_joint pin = bm_joint(TLBF_SB_PIN, bm_identity(), bm_identity());
    expect_add(b, "orphan", 1.0, COM, INERTIA, 3, &pin, TLBF_EINVAL, "unknown parent index 3");
    expect_add(b, "neg_parent", 1.0, COM, INERTIA, -1, &pin, TLBF_EINVAL, "unknown parent");
    tlbf_sb_joint bad = pin;
    bad.type = (tlbf_sb_joint_type)42;
    expect_add(b, "bad_type", 1.0, COM, INERTIA, 0, &bad, TLBF_EINVAL, "joint type");
    bad = pin;
    bad.X_PF.R[0] = 2.0; /* not a rotation */
    expect_add(b, "bad_rotation", 1.0, COM, INERTIA, 0, &bad, TLBF_EINVAL, "rotation");
    bad = pin;
    bad.X_BM.p[1] = NAN;
    expect_add(b, "nan_offset", 1.0, COM, INERTIA, 0, &bad, TLBF_ENUMERIC, "X_BM");

    /* function joints */
    tlbf_function lin;
    const double one = 1.0;
    assert_int_equal(tlbf_function_make_linear(&lin, 1, &one, 0.0, NULL), 0);
    tlbf_sb_joint fj = bm_joint(TLBF_SB_FUNCTION, bm_identity(), bm_identity());
    fj.n_mobilities = 2;
    fj.axes[0].axis[2] = 1;
    fj.axes[0].function = &lin;
    fj.axes[0].n_args = 1;
    fj.axes[0].args[0] = 0;
    expect_add(b, "unused_mob", 1.0, COM, INERTIA, 0, &fj, TLBF_EINVAL,
               "mobility 1 drives no axis");
    fj.axes[1].axis[2] = 1; /* parallel to axis 0 */
    fj.axes[1].function = &lin;
    fj.axes[1].n_args = 1;
    fj.axes[1].args[0] = 1;
    expect_add(b, "parallel", 1.0, COM, INERTIA, 0, &fj, TLBF_EINVAL, "parallel");
    fj.axes[1].axis[2] = 0;
    fj.axes[1].axis[1] = 1;
    fj.axes[1].args[0] = 5;
    expect_add(b, "bad_arg", 1.0, COM, INERTIA, 0, &fj, TLBF_EINVAL, "mobility 5");
    fj.axes[1].args[0] = 1;
    fj.axes[1].n_args = 2; /* function takes 1 */
    fj.axes[1].args[1] = 0;
    expect_add(b, "arg_count", 1.0, COM, INERTIA, 0, &fj, TLBF_EINVAL, "takes 1");
    fj.axes[1].n_args = 1;
    fj.n_mobilities = 7;
    expect_add(b, "too_many", 1.0, COM, INERTIA, 0, &fj, TLBF_EINVAL, "7 mobilities");
    fj.n_mobilities = 2;
    tlbf_error err = {0};
    int body, q0;
    assert_int_equal(tlbf_sb_add_body(b, "fj_ok", 1.0, COM, INERTIA, 0, &fj, &body, &q0, &err), 0);
    assert_int_equal(q0, 0);
    assert_int_equal(tlbf_sb_add_body(b, "pin_ok", 1.0, COM, INERTIA, body, &pin, &body, &q0, &err),
                     0);
    assert_int_equal(q0, 2);

    /* couplings */
    const int ind0[1] = {0}, ind9[1] = {9};
    assert_int_equal(tlbf_sb_add_coupling(b, 7, 1, ind0, &lin, &err), TLBF_EINVAL);
    assert_non_null(strstr(err.message, "dependent coordinate 7"));
    assert_int_equal(tlbf_sb_add_coupling(b, 2, 1, ind9, &lin, &err), TLBF_EINVAL);
    assert_int_equal(tlbf_sb_add_coupling(b, 0, 1, ind0, &lin, &err), TLBF_EINVAL);
    assert_non_null(strstr(err.message, "both"));
    const int two[2] = {0, 1};
    assert_int_equal(tlbf_sb_add_coupling(b, 2, 2, two, &lin, &err), TLBF_EINVAL);
    assert_non_null(strstr(err.message, "takes 1"));
    assert_int_equal(tlbf_sb_add_coupling(b, 2, 1, ind0, &lin, &err), 0);
    assert_int_equal(tlbf_sb_add_coupling(b, 2, 1, ind0, &lin, &err), TLBF_ERANK);
    tlbf_function broken = lin;
    double nanc[2] = {NAN, 0};
    broken.c = nanc;
    broken.work = NULL;
    const int ind1[1] = {1};
    assert_int_equal(tlbf_sb_add_coupling(b, 0, 1, ind1, &broken, &err), TLBF_ENUMERIC);
    print_message("  coupling with a NaN slope -> %s\n", err.message);
    tlbf_sb_model *m = NULL;
    assert_int_equal(tlbf_sb_build(b, &m, &err), 0);
    assert_int_equal(tlbf_sb_nconstraints(m), 1);
    tlbf_function_free(&lin);
    tlbf_sb_model_free(m);
}

static void test_bad_queries(void **state)
{
    (void)state;
    tlbf_error err = {0};
    tlbf_sb_model *m = NULL;
    assert_int_equal(bm_build_chain13(2, &m, &err), 0);
    tlbf_sb_state *s = NULL;
    assert_int_equal(tlbf_sb_state_create(m, &s, &err), 0);
    double q[13] = {0}, J[3 * 13], p[3];
    q[4] = NAN;
    assert_int_equal(tlbf_sb_set_q(m, s, q, &err), TLBF_ENUMERIC);
    assert_non_null(strstr(err.message, "q[4]"));
    q[4] = 0;
    q[2] = INFINITY;
    assert_int_equal(tlbf_sb_set_u(m, s, q, &err), TLBF_ENUMERIC);
    assert_int_equal(tlbf_sb_set_time(m, s, NAN, &err), TLBF_ENUMERIC);
    const double st[3] = {0, 0, 0}, nst[3] = {0, NAN, 0};
    assert_int_equal(tlbf_sb_station_jacobian(m, s, 7, st, J, NULL, &err), TLBF_EINVAL);
    assert_non_null(strstr(err.message, "body index 7"));
    assert_int_equal(tlbf_sb_station_jacobian(m, s, -1, st, J, NULL, &err), TLBF_EINVAL);
    assert_int_equal(tlbf_sb_frame_jacobian(m, s, 3, nst, J, NULL, &err), TLBF_ENUMERIC);
    assert_non_null(strstr(err.message, "b3_pin"));
    assert_int_equal(tlbf_sb_station_position(m, s, 99, st, p, &err), TLBF_EINVAL);
    double tau[13] = {0}, udot[13];
    tau[12] = NAN;
    assert_int_equal(tlbf_sb_forward_dynamics(m, s, tau, udot, NULL, &err), TLBF_ENUMERIC);
    assert_int_equal(tlbf_sb_inverse_dynamics(m, s, tau, udot, &err), TLBF_ENUMERIC);
    assert_int_equal(tlbf_sb_mass_matrix(NULL, s, J, &err), TLBF_EINVAL);
    tlbf_sb_model *m2 = NULL;
    assert_int_equal(tlbf_sb_build(NULL, &m2, &err), TLBF_EINVAL);
    assert_null(m2);
    assert_null(tlbf_sb_body_name(m, 42));
    /* the state still works after the failures */
    tau[12] = 0;
    assert_int_equal(tlbf_sb_forward_dynamics(m, s, tau, udot, NULL, &err), 0);
    assert_true(tlbf_all_finite(udot, 13));
    /* integrator options */
    tlbf_sb_integrator *it = NULL;
    tlbf_sb_integrator_options bad = {1e-8, 0, -1.0};
    assert_int_equal(tlbf_sb_integrator_create(m, s, &bad, NULL, NULL, &it, &err), TLBF_EINVAL);
    assert_null(it);
    tlbf_sb_integrator_options ok = {1e-6, 0, 0};
    assert_int_equal(tlbf_sb_integrator_create(m, s, &ok, NULL, NULL, &it, &err), 0);
    assert_int_equal(tlbf_sb_integrator_step_to(it, 0.01, &err), 0);
    assert_int_equal(tlbf_sb_integrator_step_to(it, 0.005, &err), TLBF_EINVAL);
    assert_non_null(strstr(err.message, "before"));
    assert_int_equal(tlbf_sb_integrator_step_to(it, NAN, &err), TLBF_EINVAL);
    tlbf_sb_integrator_free(it);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

/* A pin chain whose terminal body 'ghost' is massless (singular M), and a
 * state of it. */
static void build_massless_chain(tlbf_sb_model **m, tlbf_sb_state **s)
{
    tlbf_sb_builder *b = new_builder();
    tlbf_error err = {0};
    const double zero[6] = {0, 0, 0, 0, 0, 0};
    tlbf_sb_joint pin = bm_joint(TLBF_SB_PIN, bm_identity(), bm_identity());
    int body, q0;
    assert_int_equal(tlbf_sb_add_body(b, "massive", 1.0, COM, INERTIA, 0, &pin, &body, &q0, &err),
                     0);
    assert_int_equal(tlbf_sb_add_body(b, "ghost", 0.0, COM, zero, body, &pin, &body, &q0, &err), 0);
    *m = NULL;
    assert_int_equal(tlbf_sb_build(b, m, &err), 0);
    *s = NULL;
    assert_int_equal(tlbf_sb_state_create(*m, s, &err), 0);
}

/* A massless body on a moving joint at the end of a chain makes M singular:
 * the bridge must report it, not return NaN or abort. */
static void test_massless_body(void **state)
{
    (void)state;
    tlbf_error err = {0};
    tlbf_sb_model *m;
    tlbf_sb_state *s;
    build_massless_chain(&m, &s);
    double udot[2];
    const int rc = tlbf_sb_forward_dynamics(m, s, NULL, udot, NULL, &err);
    print_message("  massless terminal body: rc %d: %s\n", rc, err.message);
    assert_true(rc == TLBF_ENUMERIC || rc == TLBF_ESIMBODY);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

/* The same model under the integrator: Simbody throws (its step size
 * collapses). The bridge must say what it was doing and which coordinate is
 * at fault, and keep Simbody's multi-line text only as a one-line trailer. */
static void test_simbody_exception_translated(void **state)
{
    (void)state;
    tlbf_error err = {0};
    tlbf_sb_model *m;
    tlbf_sb_state *s;
    build_massless_chain(&m, &s);
    tlbf_sb_integrator *it = NULL;
    const tlbf_sb_integrator_options opt = {1e-6, 0, 0};
    assert_int_equal(tlbf_sb_integrator_create(m, s, &opt, NULL, NULL, &it, &err), 0);
    const int rc = tlbf_sb_integrator_step_to(it, 0.1, &err);
    print_message("  massless body under the integrator: rc %d: %s\n", rc, err.message);
    assert_int_equal(rc, TLBF_ESIMBODY);
    assert_int_equal(err.code, TLBF_ESIMBODY);
    const char *ours = "tlbf_sb_integrator_step_to: integrating from t = 0 to t = 0.1 failed: "
                       "coordinate 1 (joint of body 'ghost') moves nothing with inertia at t = 0 "
                       "(singular mass matrix: a massless body on a moving joint?) (Simbody: ";
    assert_int_equal(strncmp(err.message, ours, strlen(ours)), 0);
    /* Simbody's clause: its first line only, without its file:line header */
    const char *simbody = err.message + strlen(ours);
    assert_int_equal(strncmp(simbody, "Integrator step failed at time 0", 32), 0);
    assert_null(strchr(err.message, '\n'));
    assert_null(strstr(err.message, "SimTK Exception thrown at"));
    assert_int_equal(err.message[strlen(err.message) - 1], ')');
    /* and the integrator refuses to go on */
    assert_int_equal(tlbf_sb_integrator_step_to(it, 0.2, &err), TLBF_EINVAL);
    assert_string_equal(
        err.message, "tlbf_sb_integrator_step_to: the integrator failed earlier; create a new one");
    tlbf_sb_integrator_free(it);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bad_mass_and_inertia),
        cmocka_unit_test(test_bad_topology_and_joints),
        cmocka_unit_test(test_bad_queries),
        cmocka_unit_test(test_massless_body),
        cmocka_unit_test(test_simbody_exception_translated),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
