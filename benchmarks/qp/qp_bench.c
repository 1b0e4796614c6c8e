/* qp_bench.c - the effort-QP generator and the solver benchmark.
 *
 * Generated problems have the shape of static optimization (docs/math.md §6-7):
 * minimize 1/2 ||a||^2 s.t. B^T a = tau, 0 <= a <= 1, where column i of B^T is
 * muscle i's generalized force per unit activation: moment arms of 5-50 mm
 * over 1-3 neighbouring coordinates times a peak isometric force drawn
 * log-normally (median 500 N). tau is B^T a* for a feasible a* (so feasibility
 * is known by construction) except in the infeasible family, where one
 * coordinate asks for 30% more than every muscle pulling that way can give.
 * Random numbers from GSL (MT19937), deterministic in the seed.
 *
 * QPs from the shipped shoulder model along a motion are not generated yet:
 * the muscle module does not exist in this round (see docs/qp.md). */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_io.h"
#include "tlbf_qpbench.h"

#include <errno.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static void *bench_calloc(size_t count, size_t size, tlbf_error *err)
{
    void *p = calloc(count ? count : 1, size ? size : 1);
    if (!p)
        tlbf_error_set(err, TLBF_ENOMEM, "qpbench: out of memory (%zu x %zu bytes)", count, size);
    return p;
}

/* OpenBLAS (openblas-pthread cblas.h, which clashes with GSL's gsl_cblas.h here) */
void openblas_set_num_threads(int num_threads);

const char *tlbf_qp_family_name(tlbf_qp_family f)
{
    switch (f) {
    case TLBF_QPF_TYPICAL: return "typical";
    case TLBF_QPF_ACTIVE: return "active";
    case TLBF_QPF_DEGENERATE: return "degenerate";
    case TLBF_QPF_BADLY_SCALED: return "badly_scaled";
    case TLBF_QPF_INFEASIBLE: return "infeasible";
    default: return "unknown";
    }
}

void tlbf_qp_effort_free(tlbf_qp_effort *e)
{
    if (!e) return;
    free(e->storage);
    memset(e, 0, sizeof *e);
}

int tlbf_qp_effort_generate(tlbf_qp_effort *e, int r, int k, tlbf_qp_family family,
                            unsigned long seed, tlbf_error *err)
{
    memset(e, 0, sizeof *e);
    if (r <= 0 || k <= 0 || (int)family < 0 || family >= TLBF_QPF_COUNT)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "qp generator: bad size %d muscles x %d dofs or family %d", r, k,
                              (int)family);
    size_t total = (size_t)k * r + (size_t)k + 2 * (size_t)r + (size_t)r;
    e->storage = bench_calloc(total, sizeof(double), err);
    if (!e->storage) return TLBF_ENOMEM;
    double *Bt = e->storage, *tau = Bt + (size_t)k * r, *lb = tau + k, *ub = lb + r,
           *astar = ub + r;
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    if (!rng) {
        tlbf_qp_effort_free(e);
        return tlbf_error_set(err, TLBF_ENOMEM, "qp generator: no random number generator");
    }
    gsl_rng_set(rng, seed);
    const int scaled = family == TLBF_QPF_BADLY_SCALED;
    for (int i = 0; i < r; ++i) {
        double F = exp(log(500.0) + (scaled ? 2.5 : 0.8) * gsl_ran_gaussian(rng, 1.0));
        int span = 1 + (int)gsl_rng_uniform_int(rng, (unsigned long)(k < 3 ? k : 3));
        int first = (int)gsl_rng_uniform_int(rng, (unsigned long)k);
        for (int s = 0; s < span; ++s) {
            int j = (first + s) % k;
            double arm =
                (0.005 + 0.045 * gsl_rng_uniform(rng)) * (gsl_rng_uniform(rng) < 0.5 ? -1.0 : 1.0);
            Bt[j + (size_t)i * k] = arm * F;
        }
    }
    /* every coordinate gets a muscle on each side (agonist and antagonist) */
    for (int j = 0; j < k && r >= 2; ++j) {
        int ip = (int)gsl_rng_uniform_int(rng, (unsigned long)r), in;
        do
            in = (int)gsl_rng_uniform_int(rng, (unsigned long)r);
        while (in == ip);
        Bt[j + (size_t)ip * k] = fabs(Bt[j + (size_t)ip * k]) + 0.02 * 500.0;
        Bt[j + (size_t)in * k] = -fabs(Bt[j + (size_t)in * k]) - 0.02 * 500.0;
    }
    if (scaled)
        for (int j = 0; j < k; ++j) {
            double sc = pow(10.0, -3.0 + 6.0 * gsl_rng_uniform(rng));
            for (int i = 0; i < r; ++i)
                Bt[j + (size_t)i * k] *= sc;
        }
    if (family == TLBF_QPF_DEGENERATE && r >= 4) {
        int ndup = r / 5 > 1 ? r / 5 : 1, nzero = r / 10 > 1 ? r / 10 : 1;
        for (int d = 0; d < ndup; ++d) {
            int a = (int)gsl_rng_uniform_int(rng, (unsigned long)r);
            int b = (int)gsl_rng_uniform_int(rng, (unsigned long)r);
            if (a != b) memcpy(Bt + (size_t)b * k, Bt + (size_t)a * k, sizeof(double) * (size_t)k);
        }
        for (int d = 0; d < nzero; ++d) {
            int a = (int)gsl_rng_uniform_int(rng, (unsigned long)r);
            memset(Bt + (size_t)a * k, 0, sizeof(double) * (size_t)k);
        }
    }
    for (int i = 0; i < r; ++i) {
        lb[i] = 0.0;
        ub[i] = 1.0;
        double u = gsl_rng_uniform(rng);
        switch (family) {
        case TLBF_QPF_ACTIVE: astar[i] = u < 0.5 ? 1.0 : 0.3 * gsl_rng_uniform(rng); break;
        case TLBF_QPF_DEGENERATE: astar[i] = u < 0.3 ? 1.0 : 0.4 * gsl_rng_uniform(rng); break;
        case TLBF_QPF_BADLY_SCALED: astar[i] = u < 0.2 ? 1.0 : 0.6 * gsl_rng_uniform(rng); break;
        default: astar[i] = 0.05 + 0.3 * u; break;
        }
    }
    for (int j = 0; j < k; ++j) {
        double t = 0.0;
        for (int i = 0; i < r; ++i)
            t += Bt[j + (size_t)i * k] * astar[i];
        tau[j] = t;
    }
    e->expected_feasible = 1;
    if (family == TLBF_QPF_INFEASIBLE) {
        int j = (int)gsl_rng_uniform_int(rng, (unsigned long)k);
        double cap = 0.0;
        for (int i = 0; i < r; ++i)
            cap += fmax(0.0, Bt[j + (size_t)i * k]);
        tau[j] = 1.3 * cap + 1.0;
        e->expected_feasible = 0;
    }
    gsl_rng_free(rng);
    e->family = family;
    tlbf_qp_problem *p = &e->p;
    memset(p, 0, sizeof *p);
    p->n = r;
    p->m_eq = k;
    p->Aeq = Bt;
    p->ldaeq = k;
    p->beq = tau;
    p->lb = lb;
    p->ub = ub;
    p->lda = 1;
    p->ldh = r;
    return 0;
}

/* ------------------------------------------------------------ benchmark */

void tlbf_qp_bench_config_default(tlbf_qp_bench_config *c)
{
    static const int muscles[] = {6, 20, 50, 100};
    static const int equalities[] = {1, 3, 7, 13};
    memset(c, 0, sizeof *c);
    c->muscles = muscles;
    c->n_muscles = 4;
    c->equalities = equalities;
    c->n_equalities = 4;
    c->instances = 200;
    c->ipopt_instances = 20;
    c->seed = 1;
    c->out_dir = ".";
    c->write_plot = 1;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double quantile(double *v, int n, double q)
{
    if (n <= 0) return NAN;
    qsort(v, (size_t)n, sizeof(double), cmp_double);
    double pos = q * (n - 1);
    int lo = (int)floor(pos);
    int hi = lo + 1 < n ? lo + 1 : lo;
    return v[lo] + (pos - lo) * (v[hi] - v[lo]);
}

/* the configurations compared: the default sphere solver, the sphere method run
 * to its own termination (tol 1e-9, up to 200 iterations) before the same
 * polish, the literal variant, the reference, Ipopt */
#define NSOLV 5
#define REF 3
#define IPO 4
static const tlbf_qp_solver bench_solvers[NSOLV] = {
    TLBF_QP_SPHERE, TLBF_QP_SPHERE, TLBF_QP_SPHERE_LITERAL, TLBF_QP_ACTIVE_SET, TLBF_QP_IPOPT};
static const char *const bench_labels[NSOLV] = {"sphere", "sphere-converged", "sphere-literal",
                                                "active-set", "ipopt"};

/* per-instance record */
typedef struct rec {
    int ran, status, iters, polished, trivial, polish_iters;
    double obj, raw_obj, kkt, bviol, time_us, instructions;
} rec;

static double bound_violation(const tlbf_qp_problem *p, const double *x)
{
    double v = 0.0;
    for (int j = 0; j < p->n; ++j) {
        if (p->lb) v = fmax(v, p->lb[j] - x[j]);
        if (p->ub) v = fmax(v, x[j] - p->ub[j]);
    }
    return v;
}

/* Solve repeatedly for at least ~min_us of wall time (at most max_reps); the
 * time and the instructions (perf, NAN when not counted) per solve go to *t
 * and *ins. The repeated runs (warm caches) are the measurement when there
 * are any. */
static int timed_solve(tlbf_qp_workspace *w, const tlbf_qp_problem *p, tlbf_qp_solution *s,
                       int max_reps, double min_us, tlbf_bench *b, double *t, double *ins)
{
    tlbf_error err;
    tlbf_bench_mark m = tlbf_bench_start(b);
    int rc = tlbf_qp_solve(w, p, s, &err);
    tlbf_bench_sample first = tlbf_bench_stop(b, &m);
    *t = first.us;
    *ins = first.instructions;
    if (max_reps > 1 && first.us < min_us) {
        int more = (int)(min_us / fmax(first.us, 0.05));
        if (more > max_reps - 1) more = max_reps - 1;
        if (more > 0) {
            m = tlbf_bench_start(b);
            for (int k = 0; k < more; ++k)
                tlbf_qp_solve(w, p, s, &err);
            tlbf_bench_sample x = tlbf_bench_stop(b, &m);
            *t = x.us / more;
            *ins = x.instructions / more;
        }
    }
    return rc;
}

static FILE *open_out(const char *dir, const char *name, tlbf_error *err)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    if (!f) tlbf_error_set(err, TLBF_EIO, "qpbench: cannot write '%s': %s", path, strerror(errno));
    return f;
}

static const char *jnum(char *buf, double v)
{
    if (isfinite(v))
        snprintf(buf, 32, "%.6g", v);
    else
        snprintf(buf, 32, "null");
    return buf;
}

static int write_outputs(const tlbf_qp_bench_config *c, const tlbf_qp_bench_row *rows, int nr,
                         tlbf_error *err)
{
    FILE *f = open_out(c->out_dir, "qpbench.csv", err);
    if (!f) return TLBF_EIO;
    fprintf(
        f,
        "muscles,equalities,solver,instances,feasible,success,success_rate,infeasible,"
        "infeasible_detected,worst_gap,median_gap,worst_kkt,worst_bound_violation,"
        "median_iterations,median_time_us,p95_time_us,ratio_to_ipopt,ratio_to_reference,"
        "raw_worst_gap,raw_median_gap,polished_fraction,trivial_fraction,median_polish_iterations,"
        "median_instructions,callgrind_instructions,instruction_ratio_to_ipopt,"
        "instruction_ratio_to_reference,callgrind_ratio_to_ipopt,callgrind_ratio_to_reference\n");
    for (int k = 0; k < nr; ++k) {
        const tlbf_qp_bench_row *r = &rows[k];
        fprintf(f,
                "%d,%d,%s,%d,%d,%d,%.6f,%d,%d,%.3e,%.3e,%.3e,%.3e,%.1f,%.3f,%.3f,%.4g,%.4g,"
                "%.3e,%.3e,%.4f,%.4f,%.1f,%.6g,%.6g,%.4g,%.4g,%.4g,%.4g\n",
                r->muscles, r->equalities, r->label, r->n_run, r->n_feasible, r->n_success,
                r->success_rate, r->n_infeasible, r->n_infeasible_ok, r->worst_gap, r->median_gap,
                r->worst_kkt, r->worst_bound_violation, r->median_iterations, r->median_time_us,
                r->p95_time_us, r->ratio_to_ipopt, r->ratio_to_reference, r->raw_worst_gap,
                r->raw_median_gap, r->polished_fraction, r->trivial_fraction,
                r->median_polish_iterations, r->median_instructions, r->callgrind_instructions,
                r->instruction_ratio_to_ipopt, r->instruction_ratio_to_reference,
                r->callgrind_ratio_to_ipopt, r->callgrind_ratio_to_reference);
    }
    fclose(f);

    f = open_out(c->out_dir, "qpbench.json", err);
    if (!f) return TLBF_EIO;
    char b1[32], b2[32], b3[32], b4[32], b5[32], b6[32], b7[32], b8[32], b9[32];
    char i1[32], i2[32], i3[32], i4[32], i5[32], i6[32];
    fprintf(f,
            "{\n  \"config\": {\"instances\": %d, \"ipopt_instances\": %d, \"seed\": %lu, "
            "\"success_criterion\": \"status optimal, relative objective gap <= 1e-9, KKT "
            "residuals <= 1e-9\"},\n  \"rows\": [\n",
            c->instances, c->ipopt_instances, c->seed);
    for (int k = 0; k < nr; ++k) {
        const tlbf_qp_bench_row *r = &rows[k];
        fprintf(f,
                "    {\"muscles\": %d, \"equalities\": %d, \"solver\": \"%s\", \"instances\": %d, "
                "\"feasible\": %d, \"success\": %d, \"success_rate\": %s, \"infeasible\": %d, "
                "\"infeasible_detected\": %d, \"worst_gap\": %s, \"median_gap\": %s, "
                "\"worst_kkt\": %s, \"worst_bound_violation\": %s, \"median_iterations\": %.1f, "
                "\"median_time_us\": %s, \"p95_time_us\": %s, \"ratio_to_ipopt\": %s, "
                "\"ratio_to_reference\": %s, \"raw_worst_gap\": %.3e, \"raw_median_gap\": %.3e, "
                "\"polished_fraction\": %.4f, \"trivial_fraction\": %.4f, "
                "\"median_polish_iterations\": %.1f, \"median_instructions\": %s, "
                "\"callgrind_instructions\": %s, \"instruction_ratio_to_ipopt\": %s, "
                "\"instruction_ratio_to_reference\": %s, \"callgrind_ratio_to_ipopt\": %s, "
                "\"callgrind_ratio_to_reference\": %s}%s\n",
                r->muscles, r->equalities, r->label, r->n_run, r->n_feasible, r->n_success,
                jnum(b1, r->success_rate), r->n_infeasible, r->n_infeasible_ok,
                jnum(b2, r->worst_gap), jnum(b3, r->median_gap), jnum(b4, r->worst_kkt),
                jnum(b5, r->worst_bound_violation), r->median_iterations,
                jnum(b6, r->median_time_us), jnum(b7, r->p95_time_us), jnum(b8, r->ratio_to_ipopt),
                jnum(b9, r->ratio_to_reference),
                isfinite(r->raw_worst_gap) ? r->raw_worst_gap : -1.0,
                isfinite(r->raw_median_gap) ? r->raw_median_gap : -1.0, r->polished_fraction,
                r->trivial_fraction, r->median_polish_iterations, jnum(i1, r->median_instructions),
                jnum(i2, r->callgrind_instructions), jnum(i3, r->instruction_ratio_to_ipopt),
                jnum(i4, r->instruction_ratio_to_reference), jnum(i5, r->callgrind_ratio_to_ipopt),
                jnum(i6, r->callgrind_ratio_to_reference), k + 1 < nr ? "," : "");
    }
    fprintf(f, "  ]\n}\n");
    fclose(f);

    f = open_out(c->out_dir, "qpbench.md", err);
    if (!f) return TLBF_EIO;
    fprintf(f,
            "| muscles | eq | solver | success | worst gap | worst KKT | infeasible found | "
            "median it | median us | p95 us | x Ipopt | x reference | sphere point gap "
            "(median / worst) | polish it (median) | instructions (perf / callgrind) | "
            "instructions x reference |\n"
            "|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---|---:|\n");
    for (int k = 0; k < nr; ++k) {
        const tlbf_qp_bench_row *r = &rows[k];
        char raw[64] = "-", pol[32] = "-";
        if (r->solver == TLBF_QP_SPHERE) {
            snprintf(raw, sizeof raw, "%.1e / %.1e", r->raw_median_gap, r->raw_worst_gap);
            snprintf(pol, sizeof pol, "%.0f", r->median_polish_iterations);
        }
        char ins[80], insr[32], n1[32], n2[32];
        snprintf(ins, sizeof ins, "%s / %s", tlbf_bench_fmt_count(n1, r->median_instructions),
                 tlbf_bench_fmt_count(n2, r->callgrind_instructions));
        tlbf_bench_fmt_ratio(insr,
                             isfinite(r->callgrind_ratio_to_reference)
                                 ? r->callgrind_ratio_to_reference
                                 : r->instruction_ratio_to_reference);
        fprintf(f,
                "| %d | %d | %s | %d/%d | %.1e | %.1e | %d/%d | %.0f | %.1f | %.1f | %.3g | %.3g | "
                "%s | %s | %s | %s |\n",
                r->muscles, r->equalities, r->label, r->n_success, r->n_feasible, r->worst_gap,
                r->worst_kkt, r->n_infeasible_ok, r->n_infeasible, r->median_iterations,
                r->median_time_us, r->p95_time_us, r->ratio_to_ipopt, r->ratio_to_reference, raw,
                pol, ins, insr);
    }
    fclose(f);
    return 0;
}

static int write_plot(const tlbf_qp_bench_config *c, const tlbf_qp_bench_row *rows, int nr,
                      tlbf_error *err)
{
    int np = c->n_equalities;
    tlbf_plot_panel *panels = bench_calloc((size_t)np, sizeof *panels, err);
    tlbf_plot_series *series = bench_calloc((size_t)np * NSOLV, sizeof *series, err);
    double *xs = bench_calloc((size_t)np * NSOLV * (size_t)c->n_muscles, sizeof(double), err);
    double *ys = bench_calloc((size_t)np * NSOLV * (size_t)c->n_muscles, sizeof(double), err);
    char(*titles)[64] = bench_calloc((size_t)np, sizeof *titles, err);
    int rc = 0;
    if (!panels || !series || !xs || !ys || !titles) {
        rc = TLBF_ENOMEM;
        goto out;
    }
    int used = 0;
    for (int e = 0; e < np; ++e) {
        int ns = 0;
        for (int s = 0; s < NSOLV; ++s) {
            tlbf_plot_series *se = &series[used * NSOLV + ns];
            double *x = xs + ((size_t)used * NSOLV + ns) * c->n_muscles;
            double *y = ys + ((size_t)used * NSOLV + ns) * c->n_muscles;
            int cnt = 0;
            for (int k = 0; k < nr; ++k)
                if (rows[k].equalities == c->equalities[e] &&
                    !strcmp(rows[k].label, bench_labels[s]) && rows[k].n_run > 0 &&
                    rows[k].median_time_us > 0) {
                    x[cnt] = rows[k].muscles;
                    y[cnt++] = log10(rows[k].median_time_us);
                }
            if (cnt == 0) continue;
            se->x = x;
            se->y = y;
            se->n = cnt;
            se->label = bench_labels[s];
            se->color = s + 1;
            se->style = 1;
            ++ns;
        }
        if (ns == 0) continue;
        snprintf(titles[used], sizeof titles[used], "%d equalities", c->equalities[e]);
        panels[used].title = titles[used];
        panels[used].xlabel = "muscles (QP variables)";
        panels[used].ylabel = "log10 time [us]";
        panels[used].n_series = ns;
        panels[used].series = &series[used * NSOLV];
        ++used;
    }
    if (used > 0) {
        char base[4096];
        snprintf(base, sizeof base, "%s/qpbench_time", c->out_dir);
        rc = tlbf_plot_write(base, "QP solve time against problem size (same run)", used, panels, 0,
                             0, err);
    }
out:
    free(panels);
    free(series);
    free(xs);
    free(ys);
    free(titles);
    return rc;
}

/* family of instance i: a fixed mix per 20 (8 typical, 5 active, 2 degenerate,
 * 3 badly scaled, 2 infeasible) */
static tlbf_qp_family family_of(int i)
{
    int m = i % 20;
    if (m < 8) return TLBF_QPF_TYPICAL;
    if (m < 13) return TLBF_QPF_ACTIVE;
    if (m < 15) return TLBF_QPF_DEGENERATE;
    if (m < 18) return TLBF_QPF_BADLY_SCALED;
    return TLBF_QPF_INFEASIBLE;
}

/* The instances, workspaces and records of one size (muscles r x equalities k). */
typedef struct size_run {
    int r, k, N, NI;
    tlbf_qp_effort *inst; /* N generated instances */
    tlbf_qp_workspace *ws[NSOLV];
    tlbf_qp_solution sol;
    rec *recs;              /* N x NSOLV */
    double *refobj;         /* N: reference objectives, NAN if infeasible */
    double cg_first[NSOLV]; /* callgrind: instructions on the first NI instances */
    double cg_rest[NSOLV];  /* and on the others */
} size_run;

static void size_free(size_run *z)
{
    for (int i = 0; z->inst && i < z->N; ++i)
        tlbf_qp_effort_free(&z->inst[i]);
    free(z->inst);
    for (int s = 0; s < NSOLV; ++s)
        tlbf_qp_free(z->ws[s]);
    tlbf_qp_solution_free(&z->sol);
    free(z->recs);
    free(z->refobj);
    memset(z, 0, sizeof *z);
}

/* step 1: generate the size's instances, allocate every solver's workspace */
static int size_setup(const tlbf_qp_bench_config *c, int r, int k, size_run *z, tlbf_error *err)
{
    memset(z, 0, sizeof *z);
    z->r = r;
    z->k = k;
    z->N = c->instances;
    z->NI = c->ipopt_instances < z->N ? c->ipopt_instances : z->N;
    for (int s = 0; s < NSOLV; ++s)
        z->cg_first[s] = z->cg_rest[s] = NAN; /* set by callgrind mode only */
    z->inst = bench_calloc((size_t)z->N, sizeof *z->inst, err);
    z->recs = bench_calloc((size_t)z->N * NSOLV, sizeof *z->recs, err);
    z->refobj = bench_calloc((size_t)z->N, sizeof(double), err);
    if (!z->inst || !z->recs || !z->refobj) return TLBF_ENOMEM;
    for (int i = 0; i < z->N; ++i) {
        unsigned long seed = c->seed * 1000003UL + (unsigned long)r * 7919UL +
            (unsigned long)k * 104729UL + (unsigned long)i * 15485863UL;
        int rc = tlbf_qp_effort_generate(&z->inst[i], r, k, family_of(i), seed, err);
        if (rc) return rc;
    }
    tlbf_qp_options conv;
    tlbf_qp_options_default(&conv);
    conv.max_iter = 200;
    conv.tol = 1e-9;
    int rc = tlbf_qp_solution_alloc(&z->sol, r, 0, k, err);
    for (int s = 0; s < NSOLV && !rc; ++s)
        if (!(z->ws[s] = tlbf_qp_alloc(bench_solvers[s], r, 0, k, s == 1 ? &conv : NULL, err)))
            rc = err ? err->code : TLBF_ENOMEM;
    return rc;
}

/* one solve (timed: repeated) of instance i by solver s, recorded */
static void solve_record(const tlbf_qp_bench_config *c, size_run *z, int i, int s)
{
    rec *rr = &z->recs[(size_t)i * NSOLV + s];
    const int once =
        bench_solvers[s] == TLBF_QP_IPOPT || (c->bench && c->bench->mode != TLBF_BENCH_TIMING);
    const tlbf_qp_problem *p = &z->inst[i].p;
    double t, ins;
    timed_solve(z->ws[s], p, &z->sol, once ? 1 : 200, once ? 0 : 2000.0, c->bench, &t, &ins);
    rr->ran = 1;
    rr->status = z->sol.status;
    rr->iters = z->sol.iterations;
    rr->polished = z->sol.polished;
    rr->polish_iters = z->sol.polish_iterations;
    rr->trivial = z->sol.trivial;
    rr->obj = z->sol.objective;
    rr->raw_obj = z->sol.raw_objective;
    rr->kkt = tlbf_qp_kkt_max(&z->sol.kkt);
    rr->bviol = bound_violation(p, z->sol.x);
    rr->time_us = t;
    rr->instructions = ins;
    if (s == REF) z->refobj[i] = z->sol.status == TLBF_QP_OPTIMAL ? z->sol.objective : NAN;
}

/* the reference first, then the others in order */
static int solver_at(int so)
{
    return so == 0 ? REF : so <= REF ? so - 1 : so;
}

/* step 2: every solver on every instance. Timing: instance by instance with
 * the solvers interleaved, so that load hits all alike. Callgrind: solver by
 * solver, one solve each, dumped once for the first NI instances (those
 * Ipopt solves too) and once for the others. */
static void size_solve(const tlbf_qp_bench_config *c, size_run *z)
{
    if (!c->bench || c->bench->mode != TLBF_BENCH_CALLGRIND) {
        for (int i = 0; i < z->N; ++i)
            for (int so = 0; so < NSOLV; ++so) {
                const int s = solver_at(so);
                if (bench_solvers[s] != TLBF_QP_IPOPT || i < z->NI) solve_record(c, z, i, s);
            }
        return;
    }
    for (int so = 0; so < NSOLV; ++so) {
        const int s = solver_at(so);
        for (int part = 0; part < 2; ++part) {
            if (part == 1 && bench_solvers[s] == TLBF_QP_IPOPT) {
                z->cg_rest[s] = 0.0;
                continue;
            }
            for (int i = part ? z->NI : 0; i < (part ? z->N : z->NI); ++i)
                solve_record(c, z, i, s);
            char region[128];
            snprintf(region, sizeof region, "qp/%dx%d/%s/%s", z->r, z->k, bench_labels[s],
                     part ? "rest" : "first");
            double v = tlbf_bench_dump(c->bench, region);
            *(part ? &z->cg_rest[s] : &z->cg_first[s]) = v;
        }
    }
}

/* step 3: one line per instance and solver */
static void write_instances(FILE *inst, const size_run *z)
{
    for (int i = 0; i < z->N; ++i)
        for (int s = 0; s < NSOLV; ++s) {
            const rec *rr = &z->recs[(size_t)i * NSOLV + s];
            if (!rr->ran) continue;
            double ref = z->refobj[i];
            double gap = isnan(ref) ? NAN : fabs(rr->obj - ref) / fmax(fabs(ref), 1e-6);
            double rgap = isnan(ref) ? NAN : fabs(rr->raw_obj - ref) / fmax(fabs(ref), 1e-6);
            fprintf(inst,
                    "%d,%d,%d,%s,%s,%s,%.17g,%.17g,%.3e,%.3e,%.3e,%.3e,%d,%d,%d,%d,%.3f,%.0f\n",
                    z->r, z->k, i, tlbf_qp_family_name(z->inst[i].family), bench_labels[s],
                    tlbf_qp_status_name((tlbf_qp_status)rr->status), rr->obj, ref, gap, rgap,
                    rr->kkt, rr->bviol, rr->iters, rr->polish_iters, rr->polished, rr->trivial,
                    rr->time_us, rr->instructions);
        }
}

/* median of field `what` (0 time, 1 perf instructions) of solver s over
 * the instances solver `peer` ran too, divided by the peer's */
static double same_instance_ratio(const size_run *z, int s, int peer, int what, double *a,
                                  double *b)
{
    int n = 0;
    for (int i = 0; i < z->N; ++i) {
        const rec *rr = &z->recs[(size_t)i * NSOLV + s], *rp = &z->recs[(size_t)i * NSOLV + peer];
        if (rr->ran && rp->ran) {
            a[n] = what ? rr->instructions : rr->time_us;
            b[n++] = what ? rp->instructions : rp->time_us;
        }
    }
    return n ? quantile(a, n, 0.5) / quantile(b, n, 0.5) : NAN;
}

/* step 4b: speed of solver s: times, instructions, ratios on the same instances */
static void summarize_speed(const size_run *z, int s, tlbf_qp_bench_row *row, double *a, double *b)
{
    int nt = 0, ni = 0;
    for (int i = 0; i < z->N; ++i) {
        const rec *rr = &z->recs[(size_t)i * NSOLV + s];
        if (!rr->ran) continue;
        a[nt++] = rr->time_us;
        if (isfinite(rr->instructions)) b[ni++] = rr->instructions;
    }
    row->p95_time_us = quantile(a, nt, 0.95);
    row->median_time_us = quantile(a, nt, 0.5);
    row->median_instructions = quantile(b, ni, 0.5);
    row->ratio_to_reference = same_instance_ratio(z, s, REF, 0, a, b);
    row->ratio_to_ipopt = same_instance_ratio(z, s, IPO, 0, a, b);
    row->instruction_ratio_to_reference = same_instance_ratio(z, s, REF, 1, a, b);
    row->instruction_ratio_to_ipopt = same_instance_ratio(z, s, IPO, 1, a, b);
    row->callgrind_instructions = row->callgrind_ratio_to_reference =
        row->callgrind_ratio_to_ipopt = NAN;
    const double total = z->cg_first[s] + z->cg_rest[s];
    if (row->n_run > 0 && isfinite(total)) {
        row->callgrind_instructions = total / row->n_run;
        const int ipo = bench_solvers[s] == TLBF_QP_IPOPT;
        row->callgrind_ratio_to_reference =
            ipo ? z->cg_first[s] / z->cg_first[REF] : total / (z->cg_first[REF] + z->cg_rest[REF]);
        if (z->NI > 0) row->callgrind_ratio_to_ipopt = z->cg_first[s] / z->cg_first[IPO];
    }
}

/* step 4a: accuracy of solver s against the reference */
static int summarize(const size_run *z, int s, tlbf_qp_bench_row *row, tlbf_error *err)
{
    const int N = z->N;
    memset(row, 0, sizeof *row);
    row->muscles = z->r;
    row->equalities = z->k;
    row->solver = bench_solvers[s];
    snprintf(row->label, sizeof row->label, "%s", bench_labels[s]);
    double *gaps = malloc(sizeof(double) * (size_t)N * 4 + 8);
    if (!gaps) return tlbf_error_set(err, TLBF_ENOMEM, "qpbench: out of memory");
    double *rg = gaps + N, *its = rg + N, *pits = its + N;
    int ng = 0, nt = 0, npol = 0, ntriv = 0;
    for (int i = 0; i < N; ++i) {
        const rec *rr = &z->recs[(size_t)i * NSOLV + s];
        if (!rr->ran) continue;
        row->n_run++;
        pits[nt] = rr->polish_iters;
        its[nt++] = rr->iters;
        npol += rr->polished;
        ntriv += rr->trivial;
        double ref = z->refobj[i];
        if (isnan(ref)) {
            row->n_infeasible++;
            row->n_infeasible_ok += rr->status == TLBF_QP_INFEASIBLE;
            continue;
        }
        row->n_feasible++;
        double gap = fabs(rr->obj - ref) / fmax(fabs(ref), 1e-6);
        double rgap = fabs(rr->raw_obj - ref) / fmax(fabs(ref), 1e-6);
        gaps[ng] = gap;
        rg[ng++] = rgap;
        row->worst_gap = fmax(row->worst_gap, gap);
        row->raw_worst_gap = fmax(row->raw_worst_gap, rgap);
        row->worst_kkt = fmax(row->worst_kkt, rr->kkt);
        row->worst_bound_violation = fmax(row->worst_bound_violation, rr->bviol);
        if (rr->status == TLBF_QP_OPTIMAL && gap <= 1e-9 && rr->kkt <= 1e-9) row->n_success++;
    }
    row->success_rate = row->n_feasible ? (double)row->n_success / row->n_feasible : NAN;
    row->median_gap = quantile(gaps, ng, 0.5);
    row->raw_median_gap = quantile(rg, ng, 0.5);
    row->median_iterations = quantile(its, nt, 0.5);
    row->median_polish_iterations = quantile(pits, nt, 0.5);
    row->polished_fraction = nt ? (double)npol / nt : NAN;
    row->trivial_fraction = nt ? (double)ntriv / nt : NAN;
    summarize_speed(z, s, row, gaps, rg);
    free(gaps);
    return 0;
}

/* the sizes' arguments; an error when no size has fewer equalities than muscles */
static int check_config(const tlbf_qp_bench_config *c, tlbf_error *err)
{
    if (c->instances <= 0 || c->n_muscles <= 0 || c->n_equalities <= 0)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "qpbench: nothing to run (instances %d, %d sizes, "
                              "%d equality counts)",
                              c->instances, c->n_muscles, c->n_equalities);
    int runnable = 0, max_muscles = 0, min_eq = 0;
    for (int a = 0; a < c->n_muscles; ++a) {
        if (c->muscles[a] < 2 || c->muscles[a] > 2000)
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "qpbench: muscle count %d out of range [2, 2000]", c->muscles[a]);
        max_muscles = c->muscles[a] > max_muscles ? c->muscles[a] : max_muscles;
    }
    for (int a = 0; a < c->n_equalities; ++a) {
        if (c->equalities[a] < 1)
            return tlbf_error_set(err, TLBF_EINVAL, "qpbench: equality count %d must be >= 1",
                                  c->equalities[a]);
        min_eq = a == 0 || c->equalities[a] < min_eq ? c->equalities[a] : min_eq;
        for (int m = 0; m < c->n_muscles; ++m)
            runnable += c->equalities[a] < c->muscles[m];
    }
    if (!runnable)
        return tlbf_error_set(
            err, TLBF_EINVAL,
            "qpbench: nothing to run: every size has at least as many equalities "
            "as muscles (fewest equalities %d, most muscles %d); an effort QP needs "
            "fewer equalities than muscles",
            min_eq, max_muscles);
    return 0;
}

int tlbf_qp_bench_run(const tlbf_qp_bench_config *c, tlbf_qp_bench_row **rows_out, int *n_rows,
                      tlbf_error *err)
{
    *rows_out = NULL;
    *n_rows = 0;
    int rc = check_config(c, err);
    if (!rc) rc = tlbf_bench_make_dirs(c->out_dir, err);
    if (rc) return rc;
    /* small dense problems: OpenBLAS's worker threads only add latency (and
     * the machine is shared); every solver is timed single-threaded */
    openblas_set_num_threads(1);
    FILE *inst = open_out(c->out_dir, "qpbench_instances.csv", err);
    if (!inst) return TLBF_EIO;
    fprintf(inst,
            "muscles,equalities,instance,family,solver,status,objective,reference_objective,"
            "gap,raw_gap,kkt_max,bound_violation,iterations,polish_iterations,polished,trivial,"
            "time_us,instructions\n");
    tlbf_qp_bench_row *rows =
        bench_calloc((size_t)c->n_muscles * c->n_equalities * NSOLV, sizeof *rows, err);
    if (!rows) {
        fclose(inst);
        return TLBF_ENOMEM;
    }
    int nr = 0;
    for (int a = 0; a < c->n_muscles && !rc; ++a)
        for (int b = 0; b < c->n_equalities && !rc; ++b) {
            const int r = c->muscles[a], k = c->equalities[b];
            if (k >= r) continue; /* not an effort QP; check_config made sure some size is left */
            size_run z;
            rc = size_setup(c, r, k, &z, err);
            if (!rc) {
                size_solve(c, &z);
                write_instances(inst, &z);
                for (int s = 0; s < NSOLV && !rc; ++s)
                    rc = summarize(&z, s, &rows[nr++], err);
            }
            size_free(&z);
        }
    fclose(inst);
    if (!rc) rc = write_outputs(c, rows, nr, err);
    if (!rc && c->write_plot) rc = write_plot(c, rows, nr, err);
    if (rc) {
        free(rows);
        return rc;
    }
    *rows_out = rows;
    *n_rows = nr;
    return 0;
}
