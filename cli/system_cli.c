/* system_cli.c - model loading and the model/self-check summaries shared by
 * the info, check, simulate and demo subcommands. */
#include "system_cli.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

int tlbf_cli_read_model(const char *path, const char *variant, int strict, int quiet,
                        tlbf_model_desc *d, tlbf_error *err)
{
    tlbf_notes notes = {0};
    tlbf_osim_options opt = {strict};
    memset(d, 0, sizeof *d);
    tlbf_error_clear(err);
    int rc = tlbf_model_read(path, variant, &opt, d, &notes, err);
    if (!quiet)
        for (int i = 0; i < notes.count; ++i)
            tlbf_cli_note("%s", notes.lines[i]);
    tlbf_notes_free(&notes);
    if (rc) {
        /* make sure the message names the file */
        if (!strstr(err->message, path))
            tlbf_error_prefix(err, "%s: ", path);
        tlbf_model_desc_free(d);
    }
    return rc;
}

int tlbf_cli_load_model(const char *path, const char *variant, int strict, int quiet,
                        tlbf_model_desc *d)
{
    tlbf_error err = {0};
    if (tlbf_cli_read_model(path, variant, strict, quiet, d, &err)) {
        tlbf_cli_report(&err);
        return TLBF_EXIT_FAIL;
    }
    return 0;
}

int tlbf_cli_build_system(const tlbf_model_desc *d, int quiet, tlbf_system **sys, tlbf_error *err)
{
    int rc = tlbf_system_build(d, sys, err);
    if (rc)
        return rc;
    const tlbf_notes *n = tlbf_system_notes(*sys);
    if (!quiet)
        for (int i = 0; i < n->count; ++i)
            tlbf_cli_note("%s", n->lines[i]);
    return 0;
}

static const char *joint_type_name(tlbf_joint_type t)
{
    const char *name = tlbf_joint_type_name(t);
    return name ? name : "unknown";
}

static const char *motion_name(tlbf_motion_type m)
{
    return m == TLBF_MOTION_TRANSLATIONAL ? "translational"
           : m == TLBF_MOTION_COUPLED     ? "coupled"
                                          : "rotational";
}

/* counts from the system when built, else from the description */
static void counts(const tlbf_model_desc *d, const tlbf_system *sys, int *n, int *nc)
{
    if (sys) {
        *n = tlbf_system_n(sys);
        *nc = tlbf_system_nc(sys);
    } else {
        *n = tlbf_model_unlocked_coordinates(d);
        *nc = *n - tlbf_model_dof(d);
    }
}

static int coupling_of(const tlbf_model_desc *d, int coord)
{
    for (int c = 0; c < d->n_couplings; ++c)
        if (d->couplings[c].active && d->couplings[c].dependent == coord)
            return c;
    return -1;
}

static json_t *vec_json(const double *v, int n)
{
    json_t *a = json_array();
    for (int i = 0; i < n; ++i)
        json_array_append_new(a, json_real(v[i]));
    return a;
}

json_t *tlbf_cli_info_json(const tlbf_model_desc *d, const char *variant, const tlbf_system *sys,
                           const char *build_error)
{
    int n = 0, nc = 0;
    counts(d, sys, &n, &nc);
    json_t *o = json_object();
    json_object_set_new(o, "name", json_string(d->name ? d->name : ""));
    json_object_set_new(o, "source", json_string(d->source ? d->source : ""));
    if (variant)
        json_object_set_new(o, "variant", json_string(variant));
    json_object_set_new(o, "gravity", vec_json(d->gravity, 3));

    json_t *bodies = json_array();
    double total = 0;
    for (int b = 0; b < d->n_bodies; ++b) {
        const tlbf_body_desc *bd = &d->bodies[b];
        json_t *x = json_object();
        json_object_set_new(x, "name", json_string(bd->name));
        json_object_set_new(x, "mass", json_real(bd->mass));
        json_object_set_new(x, "mass_center", vec_json(bd->mass_center, 3));
        json_object_set_new(x, "inertia", vec_json(bd->inertia, 6));
        if (sys)
            json_object_set_new(x, "kinematic_only",
                                json_boolean(tlbf_system_body_is_kinematic(sys, b)));
        json_array_append_new(bodies, x);
        if (b > 0)
            total += bd->mass;
    }
    json_object_set_new(o, "bodies", bodies);
    json_object_set_new(o, "total_mass", json_real(total));

    json_t *joints = json_array();
    for (int j = 0; j < d->n_joints; ++j) {
        const tlbf_joint_desc *jd = &d->joints[j];
        json_t *x = json_object(), *cs = json_array();
        json_object_set_new(x, "name", json_string(jd->name));
        json_object_set_new(x, "type", json_string(joint_type_name(jd->type)));
        json_object_set_new(x, "parent", json_string(d->bodies[jd->parent].name));
        json_object_set_new(x, "child", json_string(d->bodies[jd->child].name));
        for (int k = 0; k < jd->n_coords; ++k)
            json_array_append_new(cs, json_string(d->coords[jd->coords[k]].name));
        json_object_set_new(x, "coordinates", cs);
        json_array_append_new(joints, x);
    }
    json_object_set_new(o, "joints", joints);

    json_t *coords = json_array();
    for (int i = 0; i < d->n_coords; ++i) {
        const tlbf_coordinate_desc *c = &d->coords[i];
        json_t *x = json_object();
        json_object_set_new(x, "name", json_string(c->name));
        json_object_set_new(x, "joint", json_string(d->joints[c->joint].name));
        json_object_set_new(x, "motion", json_string(motion_name(c->motion)));
        json_object_set_new(x, "range", vec_json(c->range, 2));
        json_object_set_new(x, "default", json_real(c->default_value));
        json_object_set_new(x, "default_speed", json_real(c->default_speed));
        json_object_set_new(x, "locked", json_boolean(c->locked));
        json_object_set_new(x, "clamped", json_boolean(c->clamped));
        int cp = c->locked ? -1 : coupling_of(d, i);
        json_object_set_new(x, "dependent", json_boolean(cp >= 0));
        if (cp >= 0)
            json_object_set_new(x, "coupling", json_string(d->couplings[cp].name));
        if (sys) {
            int si = tlbf_system_coordinate_of_desc(sys, i);
            json_object_set_new(x, "system_index", si >= 0 ? json_integer(si) : json_null());
        }
        json_array_append_new(coords, x);
    }
    json_object_set_new(o, "coordinates", coords);

    json_t *couplings = json_array();
    for (int c = 0; c < d->n_couplings; ++c) {
        const tlbf_coupling_desc *cp = &d->couplings[c];
        json_t *x = json_object(), *ind = json_array();
        json_object_set_new(x, "name", json_string(cp->name));
        json_object_set_new(x, "dependent", json_string(d->coords[cp->dependent].name));
        for (int k = 0; k < cp->n_independent; ++k)
            json_array_append_new(ind, json_string(d->coords[cp->independent[k]].name));
        json_object_set_new(x, "independent", ind);
        json_object_set_new(x, "active", json_boolean(cp->active));
        json_array_append_new(couplings, x);
    }
    json_object_set_new(o, "couplings", couplings);

    json_object_set_new(o, "n", json_integer(n));
    json_object_set_new(o, "constraints", json_integer(nc));
    json_object_set_new(o, "dof", json_integer(n - nc));
    json_object_set_new(o, "muscles", json_integer(d->n_muscles));
    json_t *mn = json_array();
    for (int m = 0; m < d->n_muscles; ++m)
        json_array_append_new(mn, json_string(d->muscles[m].name));
    json_object_set_new(o, "muscle_names", mn);
    json_object_set_new(o, "wrap_objects", json_integer(d->n_wrap_objects));

    json_t *s = json_object();
    json_object_set_new(s, "built", json_boolean(sys != NULL));
    if (sys) {
        json_object_set_new(s, "kinematic_only_bodies",
                            json_integer(tlbf_system_n_kinematic_bodies(sys)));
        json_t *notes = json_array();
        const tlbf_notes *nt = tlbf_system_notes(sys);
        for (int i = 0; i < nt->count; ++i)
            json_array_append_new(notes, json_string(nt->lines[i]));
        json_object_set_new(s, "notes", notes);
    } else if (build_error) {
        json_object_set_new(s, "error", json_string(build_error));
    }
    json_object_set_new(o, "system", s);
    return o;
}

void tlbf_cli_info_text(FILE *out, const tlbf_model_desc *d, const char *variant,
                        const tlbf_system *sys, const char *build_error, int brief)
{
    int n = 0, nc = 0;
    counts(d, sys, &n, &nc);
    int locked = 0;
    for (int i = 0; i < d->n_coords; ++i)
        locked += d->coords[i].locked;
    double total = 0;
    for (int b = 1; b < d->n_bodies; ++b)
        total += d->bodies[b].mass;
    fprintf(out, "model: %s%s%s%s (%s)\n", d->name, variant ? " [variant " : "",
            variant ? variant : "", variant ? "]" : "", d->source ? d->source : "");
    fprintf(out, "  bodies: %d besides ground (total mass %.6g kg)", d->n_bodies - 1, total);
    if (sys && tlbf_system_n_kinematic_bodies(sys))
        fprintf(out, ", %d kinematic-only", tlbf_system_n_kinematic_bodies(sys));
    fprintf(out, "\n");
    if (!brief) {
        for (int b = 1; b < d->n_bodies; ++b) {
            int j = -1;
            for (int k = 0; k < d->n_joints; ++k)
                if (d->joints[k].child == b)
                    j = k;
            fprintf(out, "    %-24s %10.6g kg  on %-9s joint %-20s to %s%s\n", d->bodies[b].name,
                    d->bodies[b].mass, j >= 0 ? joint_type_name(d->joints[j].type) : "?",
                    j >= 0 ? d->joints[j].name : "?",
                    j >= 0 ? d->bodies[d->joints[j].parent].name : "?",
                    sys && tlbf_system_body_is_kinematic(sys, b) ? "  (kinematic-only)" : "");
        }
    }
    fprintf(out, "  joints: %d\n", d->n_joints);
    fprintf(out, "  coordinates: %d (%d locked)\n", d->n_coords, locked);
    if (!brief) {
        for (int i = 0; i < d->n_coords; ++i) {
            const tlbf_coordinate_desc *c = &d->coords[i];
            int cp = c->locked ? -1 : coupling_of(d, i);
            fprintf(out, "    %-24s %-18s [%9.4f, %9.4f] default %8.4f%s", c->name,
                    d->joints[c->joint].name, c->range[0], c->range[1], c->default_value,
                    c->locked ? "  locked" : "");
            if (cp >= 0)
                fprintf(out, "  = f(");
            for (int k = 0; cp >= 0 && k < d->couplings[cp].n_independent; ++k)
                fprintf(out, "%s%s", k ? ", " : "", d->coords[d->couplings[cp].independent[k]].name);
            fprintf(out, "%s\n", cp >= 0 ? ")" : "");
        }
    }
    fprintf(out, "  system coordinates n: %d\n", n);
    fprintf(out, "  constraints m_C: %d\n", nc);
    fprintf(out, "  independent degrees of freedom n - m_C: %d\n", n - nc);
    fprintf(out, "  muscles: %d, wrap objects: %d\n", d->n_muscles, d->n_wrap_objects);
    if (!brief && d->n_muscles) {
        fprintf(out, "   ");
        for (int m = 0; m < d->n_muscles; ++m)
            fprintf(out, " %s", d->muscles[m].name);
        fprintf(out, "\n");
    }
    if (!sys && build_error)
        fprintf(out, "  dynamics: not available: %s\n", build_error);
}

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
        fprintf(out, "  %-24s %10.3e   (tolerance %.1e)  %s\n", name, v, tol, ok ? "ok" : "EXCEEDED");
}

void tlbf_cli_check_text(FILE *out, const tlbf_model_desc *d, const tlbf_check_options *opt,
                         const tlbf_check_result *r)
{
    fprintf(out, "self-check of %s: n %d, m_C %d, dof %d; %d random states (seed %lu)\n", d->name,
            r->n, r->nc, r->dof, r->samples, opt->seed);
    fig(out, "kkt_residual_max", r->kkt_residual_max, opt->tol_kkt, r->pass_kkt);
    fig(out, "jacobian_fd_error_max", r->jacobian_fd_error_max, opt->tol_jacobian, r->pass_jacobian);
    fig(out, "energy_drift_rel", r->energy_drift_rel, opt->tol_energy, r->pass_energy);
    fig(out, "constraint_drift_max", r->constraint_drift_max, opt->tol_constraint,
        r->pass_constraint);
    if (opt->duration > 0)
        fprintf(out, "  simulation: %g s without actuation, accuracy %.0e: %ld steps, %.3f s wall\n",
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
        if (tlbf_cli_int("--seed", seed, &v))
            return TLBF_EXIT_USAGE;
        if (v < 0)
            return tlbf_cli_error("--seed: must be >= 0"), TLBF_EXIT_USAGE;
        opt->seed = (unsigned long)v;
    }
    if (samples) {
        if (tlbf_cli_int("--samples", samples, &v))
            return TLBF_EXIT_USAGE;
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
        if (!d[k].text)
            continue;
        double x = 0;
        if (tlbf_cli_double(d[k].name, d[k].text, &x))
            return TLBF_EXIT_USAGE;
        if (x < 0 || (!d[k].allow_zero && x == 0))
            return tlbf_cli_error("%s: must be %s", d[k].name, d[k].allow_zero ? ">= 0" : "> 0"),
                   TLBF_EXIT_USAGE;
        *d[k].dst = x;
    }
    return 0;
}

void tlbf_cli_put_json(json_t *j, int real_precision)
{
    char *s = j ? json_dumps(j, JSON_INDENT(2) | JSON_REAL_PRECISION(real_precision)) : NULL;
    if (s) {
        puts(s);
        free(s);
    }
    json_decref(j);
}
