/* bench_system_queries - the cost of tlbf_system's order permutation: each
 * query through tlbf_system (system order, index maps, per-state scratch)
 * against the same query on the bridge directly (Simbody's order), on the
 * same state, in the same run. A 13-coordinate chain with 6 linear couplings
 * (the shoulder's sizes), described in reverse tree order so every query
 * really permutes. Prints a table of microseconds per call and the ratio;
 * writes JSON to argv[1] when given. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "tlbf_model.h"
#include "tlbf_dynamics.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

#define N 13
#define NC 6

static int build(tlbf_model_desc *d, tlbf_error *err)
{
    if (tlbf_model_desc_init(d, "bench_chain", err))
        return -1;
    d->gravity[1] = -9.81;
    int body[N + 1] = {0};
    char name[32];
    /* bodies listed deepest first */
    for (int k = N; k >= 1; --k) {
        snprintf(name, sizeof name, "b%d", k);
        body[k] = tlbf_model_add_body(d, name, err);
        d->bodies[body[k]].mass = 1.0 + 0.1 * k;
        d->bodies[body[k]].mass_center[1] = -0.1;
        d->bodies[body[k]].inertia[0] = d->bodies[body[k]].inertia[2] = 0.01;
        d->bodies[body[k]].inertia[1] = 0.004;
    }
    for (int k = N; k >= 1; --k) {
        snprintf(name, sizeof name, "j%d", k);
        int j = tlbf_model_add_joint(d, name, TLBF_JOINT_PIN, k == 1 ? 0 : body[k - 1], body[k], err);
        d->joints[j].in_parent.translation[1] = k == 1 ? 0 : -0.2;
        d->joints[j].in_parent.rotation_xyz[k % 2] = 0.5;
        snprintf(name, sizeof name, "q%d", k);
        tlbf_model_add_coordinate(d, name, j, TLBF_MOTION_ROTATIONAL, err);
    }
    for (int c = 0; c < NC; ++c) {
        snprintf(name, sizeof name, "c%d", c);
        int ci = tlbf_model_add_coupling(d, name, err);
        d->couplings[ci].dependent = c;      /* q13 .. q8 depend on q1 */
        d->couplings[ci].n_independent = 1;
        d->couplings[ci].independent[0] = N - 1;
        double s = 0.1 + 0.05 * c;
        if (tlbf_function_make_linear(&d->couplings[ci].function, 1, &s, 0.0, err))
            return -1;
    }
    return 0;
}

typedef struct row {
    const char *name;
    double sys_us, sb_us;
} row;

int main(int argc, char **argv)
{
    tlbf_error err = {0};
    tlbf_model_desc d;
    tlbf_system *sys = NULL;
    tlbf_state *st = NULL;
    if (build(&d, &err) || tlbf_system_build(&d, &sys, &err) || tlbf_state_create(sys, &st, &err)) {
        fprintf(stderr, "bench_system_queries: %s\n", err.message);
        return 1;
    }
    const tlbf_sb_model *sb = tlbf_system_sb(sys);
    /* the bridge's own state for the peer measurement */
    tlbf_sb_state *ss = NULL;
    if (tlbf_sb_state_create(sb, &ss, &err)) {
        fprintf(stderr, "bench_system_queries: %s\n", err.message);
        return 1;
    }
    static double M[N * N], v[N], w[N], Phi[NC * N], lam[NC], J[3 * N], q[N], u[N], tau[N];
    const double stn[3] = {0, -0.1, 0};
    const int reps = 4000;
    row rows[6] = {{"mass matrix", 0, 0},      {"coriolis b", 0, 0},
                   {"gravity g", 0, 0},        {"constraint Jacobian", 0, 0},
                   {"forward dynamics", 0, 0}, {"station Jacobian", 0, 0}};
    for (int i = 0; i < N; ++i)
        u[i] = 0.1 * i, tau[i] = 0.5;
    for (int r = 0; r < 6; ++r) {
        for (int pass = 0; pass < 2; ++pass) {
            double t0 = now();
            for (int k = 0; k < reps; ++k) {
                for (int i = 0; i < N; ++i)
                    q[i] = 0.3 * sin(0.01 * k + i);
                int rc = 0;
                if (pass == 0) {
                    rc |= tlbf_state_set_q(sys, st, q, &err) | tlbf_state_set_u(sys, st, u, &err);
                    switch (r) {
                    case 0: rc |= tlbf_mass_matrix(sys, st, M, &err); break;
                    case 1: rc |= tlbf_coriolis(sys, st, v, &err); break;
                    case 2: rc |= tlbf_gravity(sys, st, v, &err); break;
                    case 3: rc |= tlbf_constraint_jacobian(sys, st, Phi, &err); break;
                    case 4: rc |= tlbf_forward_dynamics(sys, st, tau, w, lam, &err); break;
                    case 5: rc |= tlbf_station_jacobian(sys, st, 1, stn, J, NULL, &err); break;
                    }
                } else {
                    rc |= tlbf_sb_set_q(sb, ss, q, &err) | tlbf_sb_set_u(sb, ss, u, &err);
                    switch (r) {
                    case 0: rc |= tlbf_sb_mass_matrix(sb, ss, M, &err); break;
                    case 1: rc |= tlbf_sb_coriolis(sb, ss, v, &err); break;
                    case 2: rc |= tlbf_sb_gravity(sb, ss, v, &err); break;
                    case 3: rc |= tlbf_sb_constraint_jacobian(sb, ss, Phi, &err); break;
                    case 4: rc |= tlbf_sb_forward_dynamics(sb, ss, tau, w, lam, &err); break;
                    case 5: rc |= tlbf_sb_station_jacobian(sb, ss, 1, stn, J, NULL, &err); break;
                    }
                }
                if (rc) {
                    fprintf(stderr, "bench_system_queries: %s\n", err.message);
                    return 1;
                }
            }
            double us = 1e6 * (now() - t0) / reps;
            if (pass == 0)
                rows[r].sys_us = us;
            else
                rows[r].sb_us = us;
        }
    }
    printf("tlbf_system query vs the bridge's (n %d, m_C %d, %d calls each, set_q + set_u + query)\n",
           N, NC, reps);
    printf("%-22s %12s %12s %8s\n", "query", "system us", "bridge us", "ratio");
    for (int r = 0; r < 6; ++r)
        printf("%-22s %12.3f %12.3f %8.3f\n", rows[r].name, rows[r].sys_us, rows[r].sb_us,
               rows[r].sys_us / rows[r].sb_us);
    if (argc > 1) {
        FILE *f = fopen(argv[1], "w");
        if (f) {
            fprintf(f, "{\"n\": %d, \"nc\": %d, \"calls\": %d, \"queries\": [", N, NC, reps);
            for (int r = 0; r < 6; ++r)
                fprintf(f, "%s{\"query\": \"%s\", \"system_us\": %.4f, \"bridge_us\": %.4f, \"ratio\": %.4f}",
                        r ? ", " : "", rows[r].name, rows[r].sys_us, rows[r].sb_us,
                        rows[r].sys_us / rows[r].sb_us);
            fprintf(f, "]}\n");
            fclose(f);
        }
    }
    tlbf_sb_state_free(ss);
    tlbf_state_free(st);
    tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
    return 0;
}
