/* check_report.c - the self-check figures (text and JSON) and the shared
 * tolerance options of `tlbf check` and `tlbf demo`. */
#include "check_report.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

static json_t *num_or_null(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

json_t *tlbf_cli_check_json(const tlbf_model_desc *d, const tlbf_check_options *opt,
                            const tlbf_check_result *r)
{
    json_t *o = json_object();
    json_object_set_new(o, "model", json_string(d->name ? d->name : ""));
    json_object_set_new(o, "source", json_string(d->source ? d->source : ""));
    json_object_set_new(o, "n", json_integer(r->n));
    json_object_set_new(o, "constraints", json_integer(r->nc));
    json_object_set_new(o, "dof", json_integer(r->dof));
    json_object_set_new(o, "samples", json_integer(r->samples));
    json_object_set_new(o, "seed", json_integer((json_int_t)opt->seed));
    json_object_set_new(o, "kkt_residual_max", num_or_null(r->kkt_residual_max));
    json_object_set_new(o, "kkt_udot_max", num_or_null(r->kkt_udot_max));
    json_object_set_new(o, "kkt_lambda_max", num_or_null(r->kkt_lambda_max));
    json_object_set_new(o, "jacobian_fd_error_max", num_or_null(r->jacobian_fd_error_max));
    json_object_set_new(o, "station_fd_error_max", num_or_null(r->station_fd_error_max));
    json_object_set_new(o, "constraint_fd_error_max", num_or_null(r->constraint_fd_error_max));
    json_object_set_new(o, "fd_columns_skipped", json_integer(r->fd_columns_skipped));
    json_object_set_new(o, "conservative", json_boolean(r->conservative));
    json_object_set_new(o, "energy_drift_rel", num_or_null(r->energy_drift_rel));
    json_object_set_new(o, "constraint_drift_max", num_or_null(r->constraint_drift_max));
    json_object_set_new(o, "energy_initial", num_or_null(r->energy_initial));
    json_object_set_new(o, "kinetic_max", num_or_null(r->kinetic_max));
    json_t *sim = json_object();
    json_object_set_new(sim, "duration", json_real(opt->duration));
    json_object_set_new(sim, "accuracy", json_real(opt->accuracy));
    json_object_set_new(sim, "steps", json_integer(r->sim_steps));
    json_object_set_new(sim, "wall_seconds", json_real(r->sim_seconds));
    json_object_set_new(o, "simulation", sim);
    json_t *tol = json_object();
    json_object_set_new(tol, "kkt_residual_max", json_real(opt->tol_kkt));
    json_object_set_new(tol, "jacobian_fd_error_max", json_real(opt->tol_jacobian));
    json_object_set_new(tol, "energy_drift_rel", json_real(opt->tol_energy));
    json_object_set_new(tol, "constraint_drift_max", json_real(opt->tol_constraint));
    json_object_set_new(o, "tolerances", tol);
    json_t *pass = json_object();
    json_object_set_new(pass, "kkt_residual_max", json_boolean(r->pass_kkt));
    json_object_set_new(pass, "jacobian_fd_error_max", json_boolean(r->pass_jacobian));
    json_object_set_new(pass, "energy_drift_rel", json_boolean(r->pass_energy));
    json_object_set_new(pass, "constraint_drift_max", json_boolean(r->pass_constraint));
    json_object_set_new(o, "pass", pass);
    json_object_set_new(o, "passed", json_boolean(r->passed));
    return o;
}

static void fig(FILE *out, const char *name, double v, double tol, int ok)
{
    if (isnan(v))
        fprintf(out, "  %-24s %10s   (tolerance %.1e)  not computed\n", name, "-", tol);
    else
        fprintf(out, "  %-24s %10.3e   (tolerance %.1e)  %s\n", name, v, tol,
                ok ? "ok" : "EXCEEDED");
}

void tlbf_cli_check_text(FILE *out, const tlbf_model_desc *d, const tlbf_check_options *opt,
                         const tlbf_check_result *r)
{
    fprintf(out, "self-check of %s: n %d, m_C %d, dof %d; %d random states (seed %lu)\n", d->name,
            r->n, r->nc, r->dof, r->samples, opt->seed);
    fig(out, "kkt_residual_max", r->kkt_residual_max, opt->tol_kkt, r->pass_kkt);
    fig(out, "jacobian_fd_error_max", r->jacobian_fd_error_max, opt->tol_jacobian,
        r->pass_jacobian);
    fig(out, "energy_drift_rel", r->energy_drift_rel, opt->tol_energy, r->pass_energy);
    fig(out, "constraint_drift_max", r->constraint_drift_max, opt->tol_constraint,
        r->pass_constraint);
    if (opt->duration > 0)
        fprintf(out,
                "  simulation: %g s without actuation, accuracy %.0e: %ld steps, %.3f s wall\n",
                opt->duration, opt->accuracy, r->sim_steps, r->sim_seconds);
    if (r->fd_columns_skipped)
        fprintf(out, "  (%d ball/free rotation columns not finite-differenced)\n",
                r->fd_columns_skipped);
    fprintf(out, "  result: %s\n", r->passed ? "PASS" : "FAIL");
}

int tlbf_cli_check_options(tlbf_check_options *opt, const char *seed, const char *samples,
                           const char *duration, const char *accuracy, const char *tol_kkt,
                           const char *tol_jacobian, const char *tol_energy,
                           const char *tol_constraint)
{
    long v = 0;
    if (seed) {
        if (tlbf_cli_int("--seed", seed, &v)) return TLBF_EXIT_USAGE;
        if (v < 0) return tlbf_cli_error("--seed: must be >= 0"), TLBF_EXIT_USAGE;
        opt->seed = (unsigned long)v;
    }
    if (samples) {
        if (tlbf_cli_int("--samples", samples, &v)) return TLBF_EXIT_USAGE;
        if (v < 1 || v > 100000)
            return tlbf_cli_error("--samples: must be between 1 and 100000"), TLBF_EXIT_USAGE;
        opt->samples = (int)v;
    }
    struct {
        const char *name, *text;
        double *dst;
        int allow_zero;
    } d[] = {{"--duration", duration, &opt->duration, 1},
             {"--accuracy", accuracy, &opt->accuracy, 0},
             {"--tol-kkt", tol_kkt, &opt->tol_kkt, 1},
             {"--tol-jacobian", tol_jacobian, &opt->tol_jacobian, 1},
             {"--tol-energy", tol_energy, &opt->tol_energy, 1},
             {"--tol-constraint", tol_constraint, &opt->tol_constraint, 1}};
    for (size_t k = 0; k < sizeof d / sizeof d[0]; ++k) {
        if (!d[k].text) continue;
        double x = 0;
        if (tlbf_cli_double(d[k].name, d[k].text, &x)) return TLBF_EXIT_USAGE;
        if (x < 0 || (!d[k].allow_zero && x == 0))
            return tlbf_cli_error("%s: must be %s", d[k].name, d[k].allow_zero ? ">= 0" : "> 0"),
                   TLBF_EXIT_USAGE;
        *d[k].dst = x;
    }
    return 0;
}
