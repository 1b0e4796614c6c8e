/* tlbf_test_muscles.c - the muscle fixtures of tests/tlbf_test_muscles.h. */
#include "tlbf_test_util.h"
#include "tlbf_test_muscles.h"

#include <string.h>

const char *const tlbf_test_chain_json =
    "{\"format\": \"tlbf-model-1\", \"default_variant\": \"constrained\", \"variants\": {"
    "\"constrained\": {\"name\": \"chain\", \"gravity\": [0, -9.81, 0],"
    " \"bodies\": ["
    "  {\"name\": \"clav\", \"mass\": 0.5, \"inertia\": [0.001, 0.001, 0.001, 0, 0, 0]},"
    "  {\"name\": \"upper_arm\", \"mass\": 2, \"mass_center\": [0, -0.15, 0],"
    "   \"inertia\": [0.01, 0.004, 0.01, 0, 0, 0]},"
    "  {\"name\": \"forearm\", \"mass\": 1.5, \"mass_center\": [0, -0.12, 0],"
    "   \"inertia\": [0.01, 0.002, 0.01, 0, 0, 0]}],"
    " \"coordinates\": ["
    "  {\"name\": \"q_c\", \"range\": [-2, 2]},"
    "  {\"name\": \"q_sh\", \"range\": [-0.8, 1.2]},"
    "  {\"name\": \"q_el\", \"range\": [0, 2.2], \"default_value\": 0.5}],"
    " \"joints\": ["
    "  {\"name\": \"sc\", \"type\": \"pin\", \"parent\": \"ground\", \"child\": \"clav\","
    "   \"coordinates\": [\"q_c\"]},"
    "  {\"name\": \"gh\", \"type\": \"pin\", \"parent\": \"clav\", \"child\": \"upper_arm\","
    "   \"in_parent\": {\"translation\": [0.05, 0, 0]}, \"coordinates\": [\"q_sh\"]},"
    "  {\"name\": \"elbow\", \"type\": \"pin\", \"parent\": \"upper_arm\", \"child\": \"forearm\","
    "   \"in_parent\": {\"translation\": [0, -0.3, 0]}, \"coordinates\": [\"q_el\"]}],"
    " \"couplings\": [{\"name\": \"rhythm\", \"dependent\": \"q_c\", \"independent\": [\"q_sh\"],"
    "   \"function\": {\"type\": \"polynomial\", \"coefficients\": [0, 0.3, 0.1]}}],"
    " \"wrap_objects\": ["
    "  {\"name\": \"elbow_cyl\", \"type\": \"cylinder\", \"body\": \"upper_arm\","
    "   \"translation\": [0, -0.3, 0], \"radius\": 0.02, \"length\": 0.1},"
    "  {\"name\": \"head\", \"type\": \"sphere\", \"body\": \"clav\","
    "   \"translation\": [0.05, 0, 0], \"radius\": 0.025}],"
    " \"muscles\": ["
    "  {\"name\": \"extensor\", \"class\": \"Thelen2003Muscle\", \"max_isometric_force\": 800,"
    "   \"optimal_fiber_length\": 0.13, \"tendon_slack_length\": 0.14,"
    "   \"pennation_angle\": 0.2, \"max_contraction_velocity\": 10,"
    "   \"path_points\": ["
    "    {\"name\": \"o\", \"body\": \"upper_arm\", \"location\": [-0.025, -0.2, 0]},"
    "    {\"name\": \"i\", \"body\": \"forearm\", \"location\": [-0.025, -0.08, 0]}],"
    "   \"path_wraps\": [{\"wrap_object\": \"elbow_cyl\"}]},"
    "  {\"name\": \"via\", \"class\": \"Thelen2003Muscle\", \"max_isometric_force\": 500,"
    "   \"optimal_fiber_length\": 0.12, \"tendon_slack_length\": 0.25,"
    "   \"pennation_angle\": 0, \"max_contraction_velocity\": 10,"
    "   \"path_points\": ["
    "    {\"name\": \"a\", \"body\": \"ground\", \"location\": [0, 0.1, 0.01]},"
    "    {\"name\": \"b\", \"body\": \"clav\", \"location\": [0.03, 0.02, 0.01]},"
    "    {\"name\": \"c\", \"body\": \"upper_arm\", \"location\": [0.01, -0.15, 0.02]},"
    "    {\"name\": \"d\", \"body\": \"forearm\", \"location\": [0, -0.1, 0.01]}]},"
    "  {\"name\": \"over_head\", \"class\": \"Thelen2003Muscle\", \"max_isometric_force\": 600,"
    "   \"optimal_fiber_length\": 0.1, \"tendon_slack_length\": 0.05,"
    "   \"pennation_angle\": 0.1, \"max_contraction_velocity\": 10,"
    "   \"path_points\": ["
    "    {\"name\": \"o\", \"body\": \"clav\", \"location\": [0.01, 0.03, 0.005]},"
    "    {\"name\": \"i\", \"body\": \"upper_arm\", \"location\": [0.03, -0.08, 0.005]}],"
    "   \"path_wraps\": [{\"wrap_object\": \"head\"}]},"
    "  {\"name\": \"cond\", \"class\": \"Thelen2003Muscle\", \"max_isometric_force\": 300,"
    "   \"optimal_fiber_length\": 0.1, \"tendon_slack_length\": 0.2,"
    "   \"pennation_angle\": 0, \"max_contraction_velocity\": 10,"
    "   \"path_points\": ["
    "    {\"name\": \"o\", \"body\": \"upper_arm\", \"location\": [0.02, -0.05, 0]},"
    "    {\"name\": \"v\", \"type\": \"conditional\", \"body\": \"upper_arm\","
    "     \"location\": [0.035, -0.2, 0], \"coordinate\": \"q_el\", \"range\": [1.0, 3.0]},"
    "    {\"name\": \"i\", \"body\": \"forearm\", \"location\": [0.02, -0.1, 0]}]},"
    "  {\"name\": \"moving\", \"class\": \"Thelen2003Muscle\", \"max_isometric_force\": 400,"
    "   \"optimal_fiber_length\": 0.15, \"tendon_slack_length\": 0.12,"
    "   \"pennation_angle\": 0.05, \"max_contraction_velocity\": 10,"
    "   \"path_points\": ["
    "    {\"name\": \"o\", \"body\": \"upper_arm\", \"location\": [0, -0.05, 0.01]},"
    "    {\"name\": \"m\", \"type\": \"moving\", \"body\": \"forearm\", \"location\": [0, 0, 0],"
    "     \"x\": {\"coordinate\": \"q_el\", \"function\": {\"type\": \"linear\","
    "             \"coefficients\": [0.01, 0.02]}},"
    "     \"y\": {\"coordinate\": null, \"function\": {\"type\": \"constant\", \"value\": -0.06}},"
    "     \"z\": {\"coordinate\": \"q_c\", \"function\": {\"type\": \"polynomial\","
    "             \"coefficients\": [0.01, 0.02, 0.03]}}}]}]},"
    "\"simple\": {\"base\": \"constrained\", \"couplings\": []}}}";

static tlbf_error err;

#define OK(call)                                                                                   \
    do {                                                                                           \
        int rc_ = (call);                                                                          \
        if (rc_) fail_msg("%s -> %d: %s", #call, rc_, err.message);                                \
    } while (0)

void tlbf_test_muscles_read(tlbf_test_muscles *f, const char *json, const char *path,
                            const char *variant)
{
    memset(f, 0, sizeof *f);
    if (json)
        OK(tlbf_model_read_json_string(json, "chain.json", variant, &f->d, &err));
    else
        OK(tlbf_model_read(path, variant, NULL, &f->d, NULL, &err));
}

void tlbf_test_muscles_build(tlbf_test_muscles *f, tlbf_path_engine engine)
{
    OK(tlbf_system_build(&f->d, &f->sys, &err));
    OK(tlbf_state_create(f->sys, &f->st, &err));
    OK(tlbf_muscle_set_create(f->sys, engine, &f->set, &err));
    f->n = tlbf_system_n(f->sys);
    f->r = tlbf_muscle_set_count(f->set);
    f->p = tlbf_muscle_set_n_independent(f->set);
}

void tlbf_test_muscles_open(tlbf_test_muscles *f, const char *json, const char *path,
                            const char *variant, tlbf_path_engine engine)
{
    tlbf_test_muscles_read(f, json, path, variant);
    tlbf_test_muscles_build(f, engine);
}

void tlbf_test_muscles_close(tlbf_test_muscles *f)
{
    tlbf_muscle_set_free(f->set);
    tlbf_state_free(f->st);
    tlbf_system_free(f->sys);
    tlbf_model_desc_free(&f->d);
    memset(f, 0, sizeof *f);
}

static unsigned long long rng_state = 88172645463325252ULL;
double tlbf_test_uniform(double lo, double hi)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return lo + (hi - lo) * (double)(rng_state >> 11) / 9007199254740992.0;
}

enum { MAX_COORDS = 64 };

void tlbf_test_random_pose(tlbf_test_muscles *f, double margin, double *q, double *u, double speed,
                           int min_solved)
{
    double qq[MAX_COORDS];
    if (f->n > MAX_COORDS) fail_msg("random pose: %d coordinates, at most %d", f->n, MAX_COORDS);
    if (!q) q = qq;
    for (int attempt = 0; attempt < 20; ++attempt) {
        for (int i = 0; i < f->n; ++i) {
            const tlbf_coordinate_desc *c = &f->d.coords[tlbf_system_coordinate_desc(f->sys, i)];
            double w = c->range[1] - c->range[0];
            q[i] = tlbf_test_uniform(c->range[0] + margin * w, c->range[1] - margin * w);
            if (u) u[i] = tlbf_test_uniform(-speed, speed);
        }
        OK(tlbf_state_set_q(f->sys, f->st, q, &err));
        if (u) OK(tlbf_state_set_u(f->sys, f->st, u, &err));
        OK(tlbf_state_assemble(f->sys, f->st, &err));
        tlbf_state_get_q(f->sys, f->st, q);
        int rc = tlbf_muscle_paths(f->set, f->st, NULL, NULL, NULL, &err);
        if (rc == 0) return;
        /* a path an engine could not solve is an error, never a number
         * (docs/paths.md); its entries are NaN */
        if (rc != TLBF_ENUMERIC) fail_msg("random pose -> %d: %s", rc, err.message);
        print_message("engine refused a pose (random pose): %s\n", err.message);
        int ok = 0;
        for (int i = 0; i < f->r; ++i)
            ok += tlbf_muscle_path_solved(f->set, i);
        if (ok >= min_solved) return;
    }
    fail_msg("20 random poses in a row with fewer than %d of %d paths solved by the %s engine",
             min_solved, f->r, tlbf_path_engine_name(tlbf_muscle_set_engine(f->set)));
}
