/* tlbf_test_muscles.h - the muscle fixtures that test_muscle_system and
 * test_effort share: the planar girdle-shoulder-elbow chain, a model opened
 * onto a muscle set, a fixed-seed generator and random poses. */
#ifndef TLBF_TEST_MUSCLES_H
#define TLBF_TEST_MUSCLES_H

#include "tlbf_dynamics.h"
#include "tlbf_model.h"
#include "tlbf_muscle.h"

/* A planar girdle-shoulder-elbow chain (pins about z): clavicle q_c, upper
 * arm q_sh, forearm q_el. Variant "constrained" couples the clavicle to the
 * shoulder nonlinearly, q_c = 0.3 q_sh + 0.1 q_sh^2; "simple" has no
 * coupling. Muscles (in this order): over a cylinder whose axis is the
 * elbow axis, through via points in 3-D, over a sphere at the shoulder,
 * with a conditional point, and with a moving point that depends on the
 * elbow and on the coupled clavicle coordinate. */
extern const char *const tlbf_test_chain_json;
enum {
    TLBF_TEST_CHAIN_EXTENSOR = 0,
    TLBF_TEST_CHAIN_VIA,
    TLBF_TEST_CHAIN_OVER_HEAD,
    TLBF_TEST_CHAIN_COND,
    TLBF_TEST_CHAIN_MOVING,
    TLBF_TEST_CHAIN_MUSCLES
};

/* A model built into a system, a state and a muscle set. */
typedef struct tlbf_test_muscles {
    tlbf_model_desc d;
    tlbf_system *sys;
    tlbf_state *st;
    tlbf_muscle_set *set;
    int n, r, p; /* coordinates, muscles, independent coordinates */
} tlbf_test_muscles;

/* Read the description: from json text when given (named "chain.json" in
 * messages), else from the file at path. Fails the test on an error. */
void tlbf_test_muscles_read(tlbf_test_muscles *f, const char *json, const char *path,
                            const char *variant);
/* Build the read description (which the caller may have edited) with the
 * given path engine. Fails the test on an error. */
void tlbf_test_muscles_build(tlbf_test_muscles *f, tlbf_path_engine engine);
/* Read and build. */
void tlbf_test_muscles_open(tlbf_test_muscles *f, const char *json, const char *path,
                            const char *variant, tlbf_path_engine engine);
void tlbf_test_muscles_close(tlbf_test_muscles *f);

/* Uniform in [lo, hi) from one fixed-seed xorshift stream per program, so
 * every run checks the same poses. */
double tlbf_test_uniform(double lo, double hi);

/* A random configuration: every coordinate uniform in its range less
 * `margin` of the width at each end (away from clamps), then the dependents
 * assembled; with u, speeds uniform in [-speed, speed] (drawn
 * after each coordinate). Poses where fewer than min_solved paths are
 * solved are drawn again, at most 20 times, each refusal printed. q (may
 * be NULL) gets the assembled q. */
void tlbf_test_random_pose(tlbf_test_muscles *f, double margin, double *q, double *u, double speed,
                           int min_solved);

#endif
