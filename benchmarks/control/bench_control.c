/* bench_control.c - cost of one task-control evaluation on the shipped
 * 13-coordinate shoulder (all quantities of MATH 2-4 and the law (39)-(41)),
 * as a ratio to Simbody's realize(Acceleration) on the same model in the
 * same run, and the real-time factor of the Fig. 7 closed-loop simulation.
 *
 *   bench_control [--model models/shoulder_desapio13.json] [--scenario models/scenarios/fig7.json]
 *                 [--iterations N] [--json FILE]
 *
 * Prints a table and writes the numbers as JSON (bench_control.json by default). */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_control.h"
#include "tlbf_dynamics.h"

#include <cblas.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int die(const tlbf_error *e)
{
    fprintf(stderr, "bench_control: error: %s\n", e->message);
    return 1;
}

/* median of 5 repetitions of `iters` calls, in microseconds per call */
#define MEDIAN5(out, iters, body)                                                   \
    do {                                                                            \
        double r_[5];                                                               \
        for (int rep_ = 0; rep_ < 5; ++rep_) {                                      \
            double t0_ = now();                                                     \
            for (long it_ = 0; it_ < (iters); ++it_) { body; }                      \
            r_[rep_] = (now() - t0_) / (double)(iters) * 1e6;                       \
        }                                                                           \
        for (int a_ = 0; a_ < 5; ++a_)                                              \
            for (int b_ = a_ + 1; b_ < 5; ++b_)                                     \
                if (r_[b_] < r_[a_]) { double t_ = r_[a_]; r_[a_] = r_[b_]; r_[b_] = t_; } \
        (out) = r_[2];                                                              \
    } while (0)

int main(int argc, char **argv)
{
    const char *model = TLBF_SOURCE_DIR "/models/shoulder_desapio13.json";
    const char *scen = TLBF_SOURCE_DIR "/models/scenarios/fig7.json";
    const char *json = "bench_control.json";  /* written in the current folder by default */
    long iters = 2000;
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--model") && i + 1 < argc) model = argv[++i];
        else if (!strcmp(argv[i], "--scenario") && i + 1 < argc) scen = argv[++i];
        else if (!strcmp(argv[i], "--json") && i + 1 < argc) json = argv[++i];
        else if (!strcmp(argv[i], "--iterations") && i + 1 < argc) iters = atol(argv[++i]);
        else {
            printf("usage: bench_control [--model FILE] [--scenario FILE] [--iterations N] [--json FILE]\n");
            return strcmp(argv[i], "--help") ? 2 : 0;
        }
    }
    openblas_set_num_threads(1);  /* as the scenario driver does: 13 x 13 matrices */
    tlbf_error err = {0};
    tlbf_model_desc d;
    tlbf_notes notes = {0};
    if (tlbf_model_read(model, "constrained", NULL, &d, &notes, &err)) return die(&err);
    tlbf_notes_free(&notes);
    tlbf_system *sys = NULL;
    tlbf_state *st = NULL;
    if (tlbf_system_build(&d, &sys, &err) || tlbf_state_create(sys, &st, &err)) return die(&err);
    const int n = tlbf_system_n(sys), mc = tlbf_system_nc(sys);
    const char *names[3] = {"elv_angle", "shoulder_elv", "shoulder_rot"};
    tlbf_task task = {TLBF_TASK_COORDINATES, "humeral_pointing", 3, {0}, 0, {0, 0, 0}};
    for (int i = 0; i < 3; ++i) {
        task.coords[i] = tlbf_system_find_coordinate(sys, names[i]);
        if (task.coords[i] < 0) {
            fprintf(stderr, "bench_control: coordinate %s not in %s\n", names[i], model);
            return 1;
        }
    }
    tlbf_task_stack stack = {1, &task, 3};
    /* a mid-motion state of the Fig. 7 run: angles and speeds away from zero */
    double *q = calloc((size_t)n, sizeof(double)), *u = calloc((size_t)n, sizeof(double));
    double *q2 = calloc((size_t)n, sizeof(double));
    tlbf_state_get_q(sys, st, q);
    double qv[3] = {0.55, 0.85, -0.2}, uv[3] = {1.2, 1.6, -0.9};
    for (int i = 0; i < 3; ++i) { q[task.coords[i]] = qv[i]; u[task.coords[i]] = uv[i]; }
    if (tlbf_state_set_q(sys, st, q, &err) || tlbf_state_set_u(sys, st, u, &err) ||
        tlbf_state_assemble(sys, st, &err))
        return die(&err);
    tlbf_state_get_q(sys, st, q);
    tlbf_state_get_u(sys, st, u);
    memcpy(q2, q, (size_t)n * sizeof(double));
    tlbf_control *ctl = NULL;
    tlbf_control_buffers buf;
    int pidx[16], np = 0;
    const char *pnames[6] = {"sternoclavicular_r2", "sternoclavicular_r3", "acromioclavicular_r1",
                             "acromioclavicular_r2", "acromioclavicular_r3", "shoulder1_r2"};
    for (int i = 0; i < 6; ++i) {
        int c = tlbf_system_find_coordinate(sys, pnames[i]);
        if (c >= 0) pidx[np++] = c;
    }
    if (tlbf_control_alloc(n, mc, 3, &ctl, &err) || tlbf_control_set_passive(ctl, np, pidx, &err) ||
        tlbf_control_buffers_alloc(sys, &stack, &buf, &err))
        return die(&err);
    double fstar[3] = {10, -5, 3};
    /* the bridge state for Simbody's own realize(Acceleration), same configuration */
    const tlbf_sb_model *sb = tlbf_system_sb(sys);
    tlbf_sb_state *sbs = NULL;
    if (tlbf_sb_state_create(sb, &sbs, &err)) return die(&err);
    int nsb = tlbf_sb_nq(sb);
    double *qsb = calloc((size_t)nsb + 1, sizeof(double)), *usb = calloc((size_t)nsb + 1, sizeof(double));
    /* system and bridge orders coincide for a model whose coordinates are in tree order (the
     * shoulder); the cost of realize() does not depend on the values anyway */
    for (int i = 0; i < n && i < nsb; ++i) { qsb[i] = q[i]; usb[i] = u[i]; }
    if (tlbf_sb_set_q(sb, sbs, qsb, &err) || tlbf_sb_set_u(sb, sbs, usb, &err)) return die(&err);

    int rc = 0;
    long flip = 0;
    /* Each call first writes q (a 1e-12 rad alternation), which invalidates every cached stage
     * in both cases, as a new integrator stage does. */
#define TOUCH_STATE()                                                                \
    do {                                                                             \
        q2[task.coords[0]] = q[task.coords[0]] + ((flip++ & 1) ? 1e-12 : 0.0);       \
        rc |= tlbf_state_set_q(sys, st, q2, &err);                                   \
    } while (0)
#define TOUCH_SB()                                                                   \
    do {                                                                             \
        qsb[0] = q[0] + ((flip++ & 1) ? 1e-12 : 0.0);                                \
        rc |= tlbf_sb_set_q(sb, sbs, qsb, &err);                                     \
    } while (0)

    double t_sb = 0, t_full = 0, t_query = 0, t_alg = 0, t_law = 0, t_touch = 0, t_touch_sb = 0;
    MEDIAN5(t_touch, iters, TOUCH_STATE());
    MEDIAN5(t_touch_sb, iters, TOUCH_SB());
    MEDIAN5(t_sb, iters, { TOUCH_SB(); rc |= tlbf_sb_realize_acceleration(sb, sbs, &err); });
    MEDIAN5(t_full, iters, {
        TOUCH_STATE();
        rc |= tlbf_control_eval(sys, st, &stack, &buf, ctl, &err);
        rc |= tlbf_control_law(ctl, fstar, NULL, NULL, NULL, NULL, &err);
    });
    MEDIAN5(t_query, iters, {
        TOUCH_STATE();
        rc |= tlbf_mass_matrix(sys, st, buf.M, &err);
        rc |= tlbf_coriolis(sys, st, buf.b, &err);
        rc |= tlbf_gravity(sys, st, buf.g, &err);
        if (!buf.phi_constant) {
            rc |= tlbf_constraint_jacobian(sys, st, buf.Phi, &err);
            rc |= tlbf_constraint_bias(sys, st, buf.Phidot_u, &err);
        }
        rc |= tlbf_task_stack_eval(sys, st, &stack, buf.x, buf.xdot, buf.J, buf.Jdot_u, buf.R, buf.work, &err);
    });
    double t_M = 0, t_b = 0, t_g = 0, t_P = 0, t_Pd = 0, t_task = 0;
    MEDIAN5(t_M, iters, { TOUCH_STATE(); rc |= tlbf_mass_matrix(sys, st, buf.M, &err); });
    MEDIAN5(t_b, iters, { TOUCH_STATE(); rc |= tlbf_coriolis(sys, st, buf.b, &err); });
    MEDIAN5(t_g, iters, { TOUCH_STATE(); rc |= tlbf_gravity(sys, st, buf.g, &err); });
    MEDIAN5(t_P, iters, { TOUCH_STATE(); rc |= tlbf_constraint_jacobian(sys, st, buf.Phi, &err); });
    MEDIAN5(t_Pd, iters, { TOUCH_STATE(); rc |= tlbf_constraint_bias(sys, st, buf.Phidot_u, &err); });
    MEDIAN5(t_task, iters, { TOUCH_STATE(); rc |= tlbf_task_stack_eval(sys, st, &stack, buf.x, buf.xdot, buf.J, buf.Jdot_u, buf.R, buf.work, &err); });
    MEDIAN5(t_alg, iters, rc |= tlbf_control_compute(ctl, buf.M, buf.b, buf.g, buf.Phi, buf.Phidot_u, buf.J,
                                                     buf.Jdot_u, &err));
    MEDIAN5(t_law, iters, rc |= tlbf_control_law(ctl, fstar, NULL, NULL, NULL, NULL, &err));
    if (rc) return die(&err);
    double t_sb_net = t_sb - t_touch_sb, t_full_net = t_full - t_touch;

    printf("Task-level control on %s (constrained: n = %d, m_C = %d, k = 3, n_p = %d)\n", model, n, mc, np);
    printf("median of 5 x %ld calls, microseconds per call (state write subtracted where noted)\n\n", iters);
    printf("  %-58s %9.2f us\n", "Simbody realize(Acceleration) (net of the q write)", t_sb_net);
    printf("  %-58s %9.2f us\n", "control evaluation: queries + algebra + law (net)", t_full_net);
    printf("  %-58s %9.2f us\n", buf.phi_constant ? "  queries M, b, g, J, Jdot u (Phi constant: reused)" : "  queries M, b, g, Phi, Phidot u, J, Jdot u", t_query);
    printf("  %-58s %9.2f / %.2f / %.2f / %.2f / %.2f / %.2f us\n",
           "    each alone after a q write: M / b / g / Phi / Phidot u / task", t_M, t_b, t_g, t_P, t_Pd, t_task);
    printf("  %-58s %9.2f us\n", "  algebra (MATH 2-4, all quantities)", t_alg);
    printf("  %-58s %9.2f us\n", "  law (39)-(41) with the passive solve", t_law);
    printf("  %-58s %9.2f us\n", "  q write (tlbf_state_set_q)", t_touch);
    printf("  %-58s %9.2f\n", "ratio control evaluation / realize(Acceleration)", t_full_net / t_sb_net);
    printf("  %-58s %9.2f\n", "ratio algebra + law / realize(Acceleration)", (t_alg + t_law) / t_sb_net);
    printf("  %-58s %9s\n", "aim: control evaluation within 50 us", t_full_net <= 50 ? "met" : "NOT met");

    /* Fig. 7 closed loop: real-time factor per variant */
    tlbf_scenario sc;
    tlbf_scenario_result res;
    if (tlbf_scenario_read(scen, &sc, &err)) return die(&err);
    tlbf_scenario_options so = {NULL, 1, 0};
    if (tlbf_scenario_run(&sc, &so, &res, &err)) return die(&err);
    printf("\nFig. 7 closed loop (%s, %g s simulated, accuracy %g, control at every dynamics evaluation)\n",
           scen, sc.duration, sc.integrator.accuracy);
    printf("  %-12s %8s %8s %8s %8s %9s %9s %10s\n", "variant", "steps", "evals", "wall s", "cpu s", "RTF wall",
           "RTF cpu", "cf err");
    for (int v = 0; v < res.n_variants; ++v) {
        const tlbf_variant_result *vr = &res.v[v];
        printf("  %-12s %8ld %8ld %8.3f %8.3f %9.2f %9.2f %10.2e\n", vr->variant, vr->steps, vr->evaluations,
               vr->wall_seconds, vr->cpu_seconds, vr->real_time_factor, vr->cpu_real_time_factor,
               vr->max_closed_form_error);
    }
    printf("  aim: at least 20x faster than real time (wall clock, both variants): %s\n",
           res.v[0].real_time_factor >= 20 && (res.n_variants < 2 || res.v[1].real_time_factor >= 20) ? "met" : "NOT met");
    /* the same run at lower integrator accuracy: cost against the closed-form error */
    printf("\nThe same run at other integrator accuracies (closed-form error vs speed)\n");
    printf("  %-9s %-12s %8s %8s %9s %9s %10s\n", "accuracy", "variant", "steps", "evals", "RTF wall", "RTF cpu", "cf err");
    const double accs[] = {1e-9, 1e-8, 1e-7, 1e-6};
    for (int a = 0; a < (int)(sizeof accs / sizeof accs[0]); ++a) {
        tlbf_scenario_result ra;
        double keep = sc.integrator.accuracy, keepc = sc.integrator.constraint_tolerance;
        sc.integrator.accuracy = accs[a];
        sc.integrator.constraint_tolerance = 0;
        if (tlbf_scenario_run(&sc, &so, &ra, &err)) return die(&err);
        for (int v = 0; v < ra.n_variants; ++v)
            printf("  %-9.0e %-12s %8ld %8ld %9.2f %9.2f %10.2e\n", accs[a], ra.v[v].variant, ra.v[v].steps,
                   ra.v[v].evaluations, ra.v[v].real_time_factor, ra.v[v].cpu_real_time_factor,
                   ra.v[v].max_closed_form_error);
        tlbf_scenario_result_free(&ra);
        sc.integrator.accuracy = keep;
        sc.integrator.constraint_tolerance = keepc;
    }
    if (json) {
        FILE *f = fopen(json, "w");
        if (f) {
            fprintf(f, "{\n  \"model\": \"%s\",\n  \"n\": %d, \"mc\": %d, \"k\": 3, \"np\": %d,\n", model, n, mc, np);
            fprintf(f, "  \"realize_acceleration_us\": %.4f,\n  \"control_evaluation_us\": %.4f,\n", t_sb_net, t_full_net);
            fprintf(f, "  \"queries_us\": %.4f, \"algebra_us\": %.4f, \"law_us\": %.4f,\n", t_query, t_alg, t_law);
            fprintf(f, "  \"ratio_control_to_realize\": %.4f,\n  \"fig7\": [\n", t_full_net / t_sb_net);
            for (int v = 0; v < res.n_variants; ++v)
                fprintf(f, "    {\"variant\": \"%s\", \"wall_s\": %.5f, \"real_time_factor\": %.3f, \"cpu_s\": %.5f, "
                           "\"cpu_real_time_factor\": %.3f, \"evaluations\": %ld}%s\n",
                        res.v[v].variant, res.v[v].wall_seconds, res.v[v].real_time_factor, res.v[v].cpu_seconds,
                        res.v[v].cpu_real_time_factor, res.v[v].evaluations,
                        v + 1 < res.n_variants ? "," : "");
            fprintf(f, "  ]\n}\n");
            fclose(f);
        }
    }
    tlbf_scenario_result_free(&res);
    tlbf_scenario_free(&sc);
    tlbf_sb_state_free(sbs);
    free(qsb); free(usb); free(q); free(u); free(q2);
    tlbf_control_buffers_free(&buf);
    tlbf_control_free(ctl);
    tlbf_state_free(st);
    tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
    return 0;
}
