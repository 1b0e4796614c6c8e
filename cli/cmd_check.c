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
           "                  [--tol-energy X] [--tol-constraint X] [--max-steps N]\n"
           "                  [--max-wall-seconds S]\n\n"
           "Dynamics self-check of a model at N random states (coordinates uniform in their\n"
           "ranges, then assembled on the couplings; random speeds and torques):\n"
           "  kkt_residual_max       Simbody's udot, lambda in the KKT system of docs/math.md sec. "
           "2 built\n"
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
           "  --duration T      simulated time in s (default %g; 0 skips the simulation;\n"
           "                    at most %g)\n"
           "  --accuracy A      integrator accuracy (default %.0e)\n"
           "  --tol-*           tolerances of the four figures\n"
           "  --variant NAME    variant of a native file\n"
           "  --strict          .osim: unsupported elements are errors\n"
           "  --max-steps N     stop the simulation after N integrator steps (default %ld)\n"
           "  --max-wall-seconds S  stop it after S s of wall time (default %g)\n\n"
           "A simulation longer than a few seconds reports its progress on stderr; one that\n"
           "meets a --max-* bound stops with exit status 1 (docs/limits.md).\n"
           "Exit status: 0 all figures within tolerance, 1 a figure exceeded it (or the\n"
           "model could not be read or compiled), 2 bad usage.\n",
           d.tol_kkt, d.tol_jacobian, d.duration, d.tol_energy, d.tol_constraint, d.seed, d.samples,
           d.duration, TLBF_MAX_DURATION, d.accuracy, TLBF_DEFAULT_MAX_STEPS,
           TLBF_DEFAULT_MAX_WALL_SECONDS);
}

/* Progress of a long simulation on stderr (the library reports, the CLI prints). */
static void print_progress(void *user, const tlbf_progress *p)
{
    (void)user;
    char line[256];
    tlbf_progress_format(p, line, sizeof line);
    fprintf(stderr, "tlbf: progress: %s\n", line);
}

/* --duration within TLBF_MAX_DURATION, --max-steps, --max-wall-seconds. */
static int check_limits(tlbf_check_options *opt, const char *max_steps, const char *max_wall)
{
    if (opt->duration > TLBF_MAX_DURATION)
        return tlbf_cli_error("check: --duration %g s is outside the accepted range [0, %g] s "
                              "(docs/limits.md)",
                              opt->duration, TLBF_MAX_DURATION),
               TLBF_EXIT_USAGE;
    if (max_steps &&
        (tlbf_cli_int("--max-steps", max_steps, &opt->limits.max_steps) ||
         opt->limits.max_steps < 1))
        return tlbf_cli_error("check: --max-steps must be a positive integer"), TLBF_EXIT_USAGE;
    if (max_wall &&
        (tlbf_cli_double("--max-wall-seconds", max_wall, &opt->limits.max_wall_seconds) ||
         !(opt->limits.max_wall_seconds > 0)))
        return tlbf_cli_error("check: --max-wall-seconds must be a positive number"),
               TLBF_EXIT_USAGE;
    /* the first report after this long: a check of a few seconds prints none */
    opt->limits.progress = print_progress;
    opt->limits.progress_interval = 2.0;
    return 0;
}

int tlbf_cmd_check(int argc, char **argv)
{
    enum {
        JSON,
        SEED,
        SAMPLES,
        DURATION,
        ACCURACY,
        TK,
        TJ,
        TE,
        TC,
        VARIANT,
        STRICT,
        MAXSTEPS,
        MAXWALL,
        NOPT
    };
    tlbf_cli_option o[NOPT] = {{"--json", 0, NULL},
                               {"--seed", 1, NULL},
                               {"--samples", 1, NULL},
                               {"--duration", 1, NULL},
                               {"--accuracy", 1, NULL},
                               {"--tol-kkt", 1, NULL},
                               {"--tol-jacobian", 1, NULL},
                               {"--tol-energy", 1, NULL},
                               {"--tol-constraint", 1, NULL},
                               {"--variant", 1, NULL},
                               {"--strict", 0, NULL},
                               {"--max-steps", 1, NULL},
                               {"--max-wall-seconds", 1, NULL}};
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
    if (!rc) rc = check_limits(&opt, o[MAXSTEPS].value, o[MAXWALL].value);
    if (rc) return rc;
    tlbf_model_desc d;
    if (tlbf_cli_load_model(pos[0], o[VARIANT].value, o[STRICT].value != NULL, 0, &d))
        return TLBF_EXIT_FAIL;
    tlbf_system *sys = NULL;
    tlbf_error err = {0};
    /* the compiler's messages name the model file as given (the reader's
     * source may be its base name; the report below keeps the reader's) */
    char *reader_source = d.source;
    d.source = (char *)pos[0];
    rc = tlbf_cli_build_system(&d, 0, &sys, &err);
    d.source = reader_source;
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
