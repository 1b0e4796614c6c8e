/* cmd_effort.c - `tlbf effort MODEL --state FILE`: the muscle effort
 * quantities of docs/math.md eqs. (47)-(49) at one state (docs/cli.md,
 * "tlbf effort"): the least-norm activations and their effort U, the
 * bounded QP's activations and U, and the muscular capacity matrix on the
 * constraint manifold, through core/analysis (tlbf_activation_qp,
 * tlbf_effort_capacity). */
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "load_model.h"
#include "tlbf_analysis.h"

#define MAX_LOADS 64

static void help(void)
{
    printf(
        "usage: tlbf effort MODEL --state FILE [--time T] [--variant V] [--load COORD=VALUE ...]\n"
        "                   [--solver S] [--no-physiology] [--physiology opensim2|opensim4]\n"
        "                   [--isometric] [--json] [--out FILE] [--strict]\n\n"
        "The muscle effort at one state (docs/math.md eqs. (47)-(52)): the activations a that\n"
        "hold the model against gravity (and the loads) on its constraint manifold,\n"
        "E^T (B^T a + tau_passive) = E^T (g(q) + tau_load), B^T = -L^T F:\n"
        "  least-norm a (47) and U = ||a||^2 (48), bounds ignored;\n"
        "  the bounded QP's a and U (min ||a||^2 with 0 <= a <= 1, eqs. (50)-(52));\n"
        "  the muscular capacity C = E^T L^T F F^T L E (49), one row and column per\n"
        "  independent coordinate.\n"
        "F_ii is the muscle's active force gain at the state (rigid tendon,\n"
        "force-length-velocity), or its maximum isometric force with --no-physiology;\n"
        "for .osim files of version below 30000 with Thelen2003Muscles, OpenSim 2's force per\n"
        "unit activation, as tlbf so (a note says so).\n\n"
        "  --state FILE      .sto/.mot: a column per coordinate (its name, or OpenSim's\n"
        "                    /jointset/<joint>/<coord>/value) and optionally speeds\n"
        "                    (/.../speed); inDegrees=yes angles are converted\n"
        "  --time T          the row at time T (default: the first row)\n"
        "  --variant V       variant of a native model file\n"
        "  --load COORD=VAL  a generalized force (N m or N) the muscles must hold as well;\n"
        "                    repeatable\n"
        "  --solver S        sphere (default), active-set, ipopt or sphere-literal\n"
        "  --no-physiology   F_ii = maximum isometric force, no passive force\n"
        "  --physiology R    F_ii's formula: 'opensim4' (rigid tendon, active gain) or\n"
        "                    'opensim2' (isometric force with elastic tendon, passive force\n"
        "                    included, times a generic force-velocity factor: OpenSim 2's\n"
        "                    static optimization); default: the model file decides, as tlbf so\n"
        "  --isometric       speeds taken as 0 (no force-velocity effect)\n"
        "  --json            print the result as JSON instead of text\n"
        "  --out FILE        also write the JSON to FILE\n"
        "  --strict          .osim: unsupported elements are errors\n\n"
        "A state the muscles cannot hold is reported (U = inf, the best activations within\n"
        "[0, 1] and by how much they miss), not an error.\n");
}

/* "COORD=VALUE" pulled out of argv (the rest stays for tlbf_cli_begin). */
static int take_loads(int *argc, char **argv, const char **loads)
{
    int n = 0, out = 1;
    for (int i = 1; i < *argc; ++i) {
        const char *value = NULL;
        if (!strcmp(argv[i], "--load")) {
            if (i + 1 >= *argc) {
                tlbf_cli_error("effort: option --load needs a value COORD=VALUE");
                return -1;
            }
            value = argv[++i];
        } else if (!strncmp(argv[i], "--load=", 7)) {
            value = argv[i] + 7;
        } else {
            argv[out++] = argv[i];
            continue;
        }
        if (n == MAX_LOADS) {
            tlbf_cli_error("effort: more than %d --load options", MAX_LOADS);
            return -1;
        }
        loads[n++] = value;
    }
    *argc = out;
    return n;
}

/* The loads as a generalized force over the system coordinates. */
static int parse_loads(const tlbf_system *sys, int n, const char **loads, double *tau_load)
{
    for (int k = 0; k < n; ++k) {
        const char *eq = strchr(loads[k], '=');
        char name[256];
        if (!eq || eq == loads[k] || (size_t)(eq - loads[k]) >= sizeof name) {
            tlbf_cli_error("effort: --load '%s' is not COORD=VALUE", loads[k]);
            return TLBF_EXIT_USAGE;
        }
        snprintf(name, sizeof name, "%.*s", (int)(eq - loads[k]), loads[k]);
        int c = tlbf_system_find_coordinate(sys, name);
        if (c < 0) {
            tlbf_cli_error("effort: --load '%s': '%s' is not an unlocked coordinate of the model",
                           loads[k], name);
            return TLBF_EXIT_USAGE;
        }
        double v;
        if (tlbf_cli_double("--load", eq + 1, &v)) return TLBF_EXIT_USAGE;
        tau_load[c] += v;
    }
    return 0;
}

/* Column of coordinate i of the description in the state table: its name,
 * or OpenSim's /jointset/<joint>/<coord>/<what>; -1 when absent. */
static int state_column(const tlbf_table *t, const tlbf_model_desc *d, int i, const char *what)
{
    char label[512];
    if (!strcmp(what, "value")) {
        int c = tlbf_table_find(t, d->coords[i].name);
        if (c >= 0) return c;
    }
    snprintf(label, sizeof label, "/jointset/%s/%s/%s", d->joints[d->coords[i].joint].name,
             d->coords[i].name, what);
    return tlbf_table_find(t, label);
}

/* The row of the state file at time T (the nearest, within 1e-9 s), or the
 * first. */
static int pick_row(const tlbf_table *t, const char *path, const char *time_text, int *row)
{
    *row = 0;
    if (t->n_rows < 1) return tlbf_cli_error("effort: %s: the state file has no rows", path);
    if (!time_text) return 0;
    double T;
    if (tlbf_cli_double("--time", time_text, &T)) return TLBF_EXIT_USAGE;
    for (int k = 0; k < t->n_rows; ++k)
        if (fabs(t->time[k] - T) <= 1e-9 * fmax(1.0, fabs(T))) {
            *row = k;
            return 0;
        }
    return tlbf_cli_error("effort: %s: no row at time %g (the file spans %g to %g s)", path, T,
                          t->time[0], t->time[t->n_rows - 1]);
}

/* Coordinates (and speeds, when the file has them) of the row into st. */
static int set_state(const tlbf_system *sys, tlbf_state *st, const char *path,
                     const char *time_text, tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    tlbf_table t;
    if (tlbf_table_read(path, &t, err)) return tlbf_cli_report(err);
    if (t.unit_note) tlbf_cli_note("%s", t.unit_note);
    int row, code = pick_row(&t, path, time_text, &row), n = tlbf_system_n(sys);
    double *q = calloc((size_t)n + 1, sizeof *q), *u = calloc((size_t)n + 1, sizeof *u);
    char missing[1024] = "";
    size_t len = 0;
    for (int i = 0; !code && q && u && i < n; ++i) {
        int di = tlbf_system_coordinate_desc(sys, i);
        int cq = state_column(&t, d, di, "value"), cu = state_column(&t, d, di, "speed");
        double scale = t.in_degrees && d->coords[di].motion == TLBF_MOTION_ROTATIONAL
            ? 3.14159265358979323846 / 180.0
            : 1.0;
        if (cq < 0 && !tlbf_system_coordinate_is_dependent(sys, i) && len < sizeof missing)
            len += (size_t)snprintf(missing + len, sizeof missing - len, "%s%s", len ? ", " : "",
                                    d->coords[di].name);
        q[i] = cq >= 0 ? scale * t.data[(size_t)row * t.n_cols + cq] : d->coords[di].default_value;
        u[i] = cu >= 0 ? scale * t.data[(size_t)row * t.n_cols + cu] : 0.0;
    }
    if (!code && (!q || !u)) code = tlbf_cli_error("effort: out of memory");
    if (!code && len)
        code = tlbf_cli_error("effort: %s: the state has no column for coordinate(s) %s", path,
                              missing);
    if (!code &&
        (tlbf_state_set_q(sys, st, q, err) || tlbf_state_set_u(sys, st, u, err) ||
         tlbf_state_set_time(sys, st, t.time[row], err) || tlbf_state_assemble(sys, st, err)))
        code = tlbf_cli_report(err);
    free(q);
    free(u);
    tlbf_table_free(&t);
    return code;
}

typedef struct effort_out {
    int r, n, p;
    double *aln, *a, *C, *E, *g, *G, *rhs;
    tlbf_effort_result res;
    int rc;
    char message[TLBF_ERROR_MESSAGE_SIZE];
} effort_out;

static void effort_out_free(effort_out *o)
{
    free(o->aln);
    free(o->a);
    free(o->C);
    free(o->E);
    free(o->g);
    free(o->G);
    free(o->rhs);
}

/* The static effort rows G = E^T, rhs = E^T (g + tau_load), the QP with its
 * least-norm point, and the capacity. */
static int compute(tlbf_effort *ws, tlbf_muscle_set *set, const tlbf_system *sys, tlbf_state *st,
                   const double *tau_load, effort_out *o, tlbf_error *err)
{
    int n = o->n, p = o->p, r = o->r;
    o->aln = calloc((size_t)r, sizeof(double));
    o->a = calloc((size_t)r, sizeof(double));
    o->C = calloc((size_t)p * p + 1, sizeof(double));
    o->E = calloc((size_t)n * p + 1, sizeof(double));
    o->g = calloc((size_t)n, sizeof(double));
    o->G = calloc((size_t)p * n + 1, sizeof(double));
    o->rhs = calloc((size_t)p + 1, sizeof(double));
    if (!o->aln || !o->a || !o->C || !o->E || !o->g || !o->G || !o->rhs)
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    int rc = tlbf_muscle_set_constraint_basis(set, st, o->E, err);
    if (!rc) rc = tlbf_gravity(sys, st, o->g, err);
    if (rc) return rc;
    for (int k = 0; k < p; ++k)
        for (int j = 0; j < n; ++j) {
            o->G[k + (size_t)p * j] = o->E[j + (size_t)n * k];
            o->rhs[k] += o->E[j + (size_t)n * k] * (o->g[j] + tau_load[j]);
        }
    tlbf_error qerr = {0};
    o->rc = tlbf_activation_qp(ws, st, p, o->G, p, o->rhs, o->a, o->aln, &o->res, &qerr);
    if (o->rc && o->rc != TLBF_EINFEASIBLE) {
        *err = qerr;
        return o->rc;
    }
    snprintf(o->message, sizeof o->message, "%s", o->rc ? qerr.message : "");
    return tlbf_effort_capacity(ws, st, o->C, err);
}

static json_t *jnum(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

static json_t *to_json(const tlbf_muscle_set *set, const tlbf_system *sys, const tlbf_state *st,
                       const effort_out *o, const char *model, const char *variant)
{
    json_t *j = json_object(), *ms = json_array(), *cn = json_array(), *C = json_array();
    json_object_set_new(j, "model", json_string(model));
    if (variant) json_object_set_new(j, "variant", json_string(variant));
    json_object_set_new(j, "time", jnum(tlbf_state_get_time(sys, st)));
    json_object_set_new(j, "feasible", json_boolean(o->res.feasible));
    json_object_set_new(j, "qp_status", json_string(tlbf_qp_status_name(o->res.status)));
    json_object_set_new(j, "U", jnum(o->res.U));
    json_object_set_new(j, "U_least_norm", jnum(o->res.U_least_norm));
    json_object_set_new(j, "bounds_active", json_boolean(o->res.bounds_active));
    json_object_set_new(j, "residual", jnum(o->res.residual));
    json_object_set_new(j, "kkt", jnum(o->res.kkt));
    if (o->rc) json_object_set_new(j, "message", json_string(o->message));
    for (int i = 0; i < o->r; ++i) {
        json_t *m = json_object();
        json_object_set_new(m, "name", json_string(tlbf_muscle_set_desc(set, i)->name));
        json_object_set_new(m, "activation", jnum(o->a[i]));
        json_object_set_new(m, "least_norm_activation", jnum(o->aln[i]));
        json_array_append_new(ms, m);
    }
    json_object_set_new(j, "muscles", ms);
    for (int k = 0; k < o->p; ++k) {
        int c = tlbf_muscle_set_independent(set, k);
        json_array_append_new(cn, json_string(tlbf_system_coordinate_name(sys, c)));
        json_t *row = json_array();
        for (int l = 0; l < o->p; ++l)
            json_array_append_new(row, jnum(o->C[k + (size_t)o->p * l]));
        json_array_append_new(C, row);
    }
    json_object_set_new(j, "independent_coordinates", cn);
    json_object_set_new(j, "capacity", C);
    return j;
}

static void print_text(const tlbf_muscle_set *set, const tlbf_system *sys, const tlbf_state *st,
                       const effort_out *o)
{
    printf("effort at t = %g s: %d muscles, %d coordinates (%d independent)\n",
           tlbf_state_get_time(sys, st), o->r, o->n, o->p);
    printf("  U least-norm (48) %.10g%s\n", o->res.U_least_norm,
           o->res.bounds_active ? "  (its activations leave [0, 1])" : "");
    if (o->res.feasible)
        printf("  U bounded QP      %.10g  (%s, residual %.3g, KKT %.3g)\n", o->res.U,
               tlbf_qp_status_name(o->res.status), o->res.residual, o->res.kkt);
    else
        printf("  U bounded QP      inf: %s\n", o->message);
    printf("  %-16s %14s %14s\n", "muscle", "least-norm a", "QP a");
    for (int i = 0; i < o->r; ++i)
        printf("  %-16s %14.8f %14.8f\n", tlbf_muscle_set_desc(set, i)->name, o->aln[i], o->a[i]);
    printf("  capacity E^T L^T F F^T L E (N^2 m^2):\n  %-22s", "");
    for (int l = 0; l < o->p; ++l)
        printf(" %13.13s", tlbf_system_coordinate_name(sys, tlbf_muscle_set_independent(set, l)));
    printf("\n");
    for (int k = 0; k < o->p; ++k) {
        printf("  %-22.22s", tlbf_system_coordinate_name(sys, tlbf_muscle_set_independent(set, k)));
        for (int l = 0; l < o->p; ++l)
            printf(" %13.6g", o->C[k + (size_t)o->p * l]);
        printf("\n");
    }
}

/* The options into effort options; TLBF_EXIT_USAGE on a bad one. */
static int effort_options(const tlbf_cli_option *o, tlbf_effort_options *eo)
{
    tlbf_effort_options_default(eo);
    tlbf_error err = {0};
    if (o[3].value && tlbf_qp_solver_from_name(o[3].value, &eo->solver, &err)) {
        tlbf_cli_error("effort: --solver: %s", err.message);
        return TLBF_EXIT_USAGE;
    }
    eo->physiology = o[4].value == NULL;
    eo->speed_scale = o[5].value ? 0.0 : 1.0;
    const char *rules = o[9].value;
    if (rules && strcmp(rules, "opensim2") == 0)
        eo->rules = TLBF_OPENSIM_2;
    else if (rules && strcmp(rules, "opensim4") == 0)
        eo->rules = TLBF_OPENSIM_4;
    else if (rules)
        return tlbf_cli_error("effort: --physiology is 'opensim2' or 'opensim4', not '%s'", rules),
               TLBF_EXIT_USAGE;
    if (rules && !eo->physiology)
        return tlbf_cli_error("effort: --physiology %s and --no-physiology exclude each other",
                              rules),
               TLBF_EXIT_USAGE;
    return 0;
}

static int run(const char *model, const tlbf_cli_option *o, int n_loads, const char **loads)
{
    tlbf_effort_options eo;
    int code = effort_options(o, &eo);
    if (code) return code;
    tlbf_model_desc d;
    if (tlbf_cli_load_model(model, o[2].value, o[8].value != NULL, 0, &d)) return TLBF_EXIT_FAIL;
    tlbf_system *sys = NULL;
    tlbf_state *st = NULL;
    tlbf_muscle_set *set = NULL;
    tlbf_effort *ws = NULL;
    tlbf_error err = {0};
    effort_out out = {0};
    double *tau_load = NULL;
    if (tlbf_cli_build_system(&d, 0, &sys, &err) || tlbf_state_create(sys, &st, &err) ||
        tlbf_muscle_set_create(sys, TLBF_PATHS_ANALYTIC, &set, &err) ||
        tlbf_effort_create(set, &eo, &ws, &err)) {
        code = tlbf_cli_report(&err);
        goto done;
    }
    if (eo.physiology && eo.rules == TLBF_OPENSIM_AUTO && tlbf_effort_rules(ws) == TLBF_OPENSIM_2)
        tlbf_cli_note("effort: %s: an OpenSim 2 document whose muscles are all Thelen2003Muscle: "
                      "F_ii is OpenSim 2's isokinetic force per unit activation, as tlbf so "
                      "(--physiology opensim4 gives OpenSim 4's)",
                      model);
    out.r = tlbf_muscle_set_count(set);
    out.n = tlbf_system_n(sys);
    out.p = tlbf_muscle_set_n_independent(set);
    if (!(tau_load = calloc((size_t)out.n, sizeof *tau_load))) {
        code = tlbf_cli_error("effort: out of memory");
        goto done;
    }
    if ((code = parse_loads(sys, n_loads, loads, tau_load)) ||
        (code = set_state(sys, st, o[0].value, o[1].value, &err)))
        goto done;
    if (compute(ws, set, sys, st, tau_load, &out, &err)) {
        code = tlbf_cli_report(&err);
        goto done;
    }
    json_t *j = to_json(set, sys, st, &out, model, o[2].value);
    json_object_set_new(j, "physiology",
                        json_string(!eo.physiology                                ? "none"
                                        : tlbf_effort_rules(ws) == TLBF_OPENSIM_2 ? "opensim2"
                                                                                  : "opensim4"));
    if (o[6].value) {
        char *text = json_dumps(j, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
        if (text) printf("%s\n", text);
        free(text);
    } else {
        print_text(set, sys, st, &out);
    }
    if (o[7].value) {
        if (json_dump_file(j, o[7].value, JSON_INDENT(2) | JSON_REAL_PRECISION(17)))
            code = tlbf_cli_error("effort: %s: cannot write the result", o[7].value);
        else if (!o[6].value)
            printf("wrote %s\n", o[7].value);
    }
    json_decref(j);
    if (out.rc) {
        /* the library numbers the demand rows; here they are the independent coordinates */
        char rows[1024] = "";
        size_t len = 0;
        for (int k = 0; k < out.p && len < sizeof rows; ++k)
            len += (size_t)snprintf(
                rows + len, sizeof rows - len, "%s%d %s", k ? ", " : "", k,
                tlbf_system_coordinate_name(sys, tlbf_muscle_set_independent(set, k)));
        tlbf_cli_note("effort: %s; demand rows: %s", out.message, rows);
    }
done:
    effort_out_free(&out);
    free(tau_load);
    tlbf_effort_free(ws);
    tlbf_muscle_set_free(set);
    tlbf_state_free(st);
    tlbf_system_free(sys);
    tlbf_model_desc_free(&d);
    return code;
}

int tlbf_cmd_effort(int argc, char **argv)
{
    const char *loads[MAX_LOADS];
    int n_loads = take_loads(&argc, argv, loads);
    if (n_loads < 0) return TLBF_EXIT_USAGE;
    tlbf_cli_option o[] = {{"--state", 1, NULL},         {"--time", 1, NULL},
                           {"--variant", 1, NULL},       {"--solver", 1, NULL},
                           {"--no-physiology", 0, NULL}, {"--isometric", 0, NULL},
                           {"--json", 0, NULL},          {"--out", 1, NULL},
                           {"--strict", 0, NULL},        {"--physiology", 1, NULL}};
    const char *pos[1];
    int npos = 0, rc;
    if (tlbf_cli_begin(argc, argv, o, 10, pos, 1, 1, &npos, help,
                       "effort: expected one MODEL argument (see 'tlbf effort --help')", &rc))
        return rc;
    if (!o[0].value) {
        tlbf_cli_error("effort: --state FILE is required (see 'tlbf effort --help')");
        return TLBF_EXIT_USAGE;
    }
    return run(pos[0], o, n_loads, loads);
}
