/* cmd_check.c - `tlbf check MODEL`: the dynamics self-check (core/dynamics/tlbf_dynamics.h):
 * KKT solve vs Simbody's forward dynamics, finite-difference Jacobians, energy
 * and constraint drift of an unactuated simulation. Exits 1 when a figure
 * exceeds its tolerance. */
#include <stdio.h>

#include "cli.h"
#include "check_report.h"
#include "load_model.h"
#include "model_report.h"

static void help(void)
{
    tlbf_check_options d;
    tlbf_check_defaults(&d);
    printf("usage: tlbf check MODEL [--json] [--seed S] [--samples N] [--variant NAME] [--strict]\n"
           "                  [--duration T] [--accuracy A] [--tol-kkt X] [--tol-jacobian X]\n"
           "                  [--tol-energy X] [--tol-constraint X]\n\n"
           "Dynamics self-check of a model at N random states (coordinates uniform in their\n"
           "ranges, then assembled on the couplings; random speeds and torques):\n"
           "  kkt_residual_max       Simbody's udot, lambda in the KKT system of MATH.md sec. 2 built\n"
           "                         from the bridge's M, b, g, Phi (normwise relative residual)\n"
           "                         (tolerance %.0e)\n"
           "  jacobian_fd_error_max  mass-centre station Jacobians and Phi vs central\n"
           "                         differences, relative to max(1, |J|) (tolerance %.0e)\n"
           "  energy_drift_rel       max |E(t)-E(0)| / max(|E(0)|, KE_max, 1e-12 J) over a\n"
           "                         %g s unactuated simulation (tolerance %.0e)\n"
           "  constraint_drift_max   max |phi| over that simulation (tolerance %.0e)\n\n"
           "  --json            print the figures as JSON\n"
           "  --seed S          random seed (default %lu)\n"
           "  --samples N       random states (default %d)\n"
           "  --duration T      simulated time in s (default %g; 0 skips the simulation)\n"
           "  --accuracy A      integrator accuracy (default %.0e)\n"
           "  --tol-*           tolerances of the four figures\n"
           "  --variant NAME    variant of a native file\n"
           "  --strict          .osim: unsupported elements are errors\n\n"
           "Exit status: 0 all figures within tolerance, 1 a figure exceeded it (or the\n"
           "model could not be read or compiled), 2 bad usage.\n",
           d.tol_kkt, d.tol_jacobian, d.duration, d.tol_energy, d.tol_constraint, d.seed,
           d.samples, d.duration, d.accuracy);
}

int tlbf_cmd_check(int argc, char **argv)
{
    enum { JSON, SEED, SAMPLES, DURATION, ACCURACY, TK, TJ, TE, TC, VARIANT, STRICT, NOPT };
    tlbf_cli_option o[NOPT] = {
        {"--json", 0, NULL},          {"--seed", 1, NULL},         {"--samples", 1, NULL},
        {"--duration", 1, NULL},      {"--accuracy", 1, NULL},     {"--tol-kkt", 1, NULL},
        {"--tol-jacobian", 1, NULL},  {"--tol-energy", 1, NULL},   {"--tol-constraint", 1, NULL},
        {"--variant", 1, NULL},       {"--strict", 0, NULL}};
    const char *pos[1];
    int npos = 0, rc;
    if (tlbf_cli_begin(argc, argv, o, NOPT, pos, 1, 1, &npos, help,
                       "check: expected one MODEL argument (see 'tlbf check --help')", &rc))
        return rc;
    tlbf_check_options opt;
    tlbf_check_defaults(&opt);
    rc = tlbf_cli_check_options(&opt, o[SEED].value, o[SAMPLES].value, o[DURATION].value,
                                o[ACCURACY].value, o[TK].value, o[TJ].value, o[TE].value,
                                o[TC].value);
    if (rc)
        return rc;
    tlbf_model_desc d;
    if (tlbf_cli_load_model(pos[0], o[VARIANT].value, o[STRICT].value != NULL, 0, &d))
        return TLBF_EXIT_FAIL;
    tlbf_system *sys = NULL;
    tlbf_error err = {0};
    rc = tlbf_cli_build_system(&d, 0, &sys, &err);
    if (rc) {
        tlbf_cli_report(&err);
        tlbf_model_desc_free(&d);
        return TLBF_EXIT_FAIL;
    }
    tlbf_check_result r;
    rc = tlbf_check_run(sys, &opt, &r, &err);
    int exit_code = TLBF_EXIT_OK;
    if (rc && rc != TLBF_ETOLERANCE) {
        tlbf_error_prefix(&err, "%s: ", pos[0]);
        exit_code = tlbf_cli_report(&err);
    } else {
        if (o[JSON].value) {
            tlbf_cli_put_json(tlbf_cli_check_json(&d, &opt, &r), 6);
        } else {
            tlbf_cli_check_text(stdout, &d, &opt, &r);
        }
        if (rc == TLBF_ETOLERANCE) {
            tlbf_error_prefix(&err, "%s: ", pos[0]);
            exit_code = tlbf_cli_report(&err);
        }
    }
    tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
    return exit_code;
}
