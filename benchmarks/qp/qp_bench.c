/* qp_bench.c - the effort-QP generator and the solver benchmark (issue 4).
 *
 * Generated problems have the shape of static optimization (MATH §6-7):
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
#include <time.h>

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
    if (!e)
        return;
    free(e->storage);
    memset(e, 0, sizeof *e);
}

int tlbf_qp_effort_generate(tlbf_qp_effort *e, int r, int k, tlbf_qp_family family,
                            unsigned long seed, tlbf_error *err)
{
    memset(e, 0, sizeof *e);
    if (r <= 0 || k <= 0 || (int)family < 0 || family >= TLBF_QPF_COUNT)
        return tlbf_error_set(err, TLBF_EINVAL, "qp generator: bad size %d muscles x %d dofs or family %d",
                              r, k, (int)family);
    size_t total = (size_t)k * r + (size_t)k + 2 * (size_t)r + (size_t)r;
    e->storage = bench_calloc(total, sizeof(double), err);
    if (!e->storage)
        return TLBF_ENOMEM;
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
            double arm = (0.005 + 0.045 * gsl_rng_uniform(rng)) *
                         (gsl_rng_uniform(rng) < 0.5 ? -1.0 : 1.0);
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
            if (a != b)
                memcpy(Bt + (size_t)b * k, Bt + (size_t)a * k, sizeof(double) * (size_t)k);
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

static double now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double quantile(double *v, int n, double q)
{
    if (n <= 0)
        return NAN;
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
static const tlbf_qp_solver bench_solvers[NSOLV] = {TLBF_QP_SPHERE, TLBF_QP_SPHERE,
                                                    TLBF_QP_SPHERE_LITERAL, TLBF_QP_ACTIVE_SET,
                                                    TLBF_QP_IPOPT};
static const char *const bench_labels[NSOLV] = {"sphere", "sphere-converged", "sphere-literal",
                                                "active-set", "ipopt"};

/* per-instance record */
typedef struct rec {
    int ran, status, iters, polished, trivial, polish_iters;
    double obj, raw_obj, kkt, bviol, time_us;
} rec;

static double bound_violation(const tlbf_qp_problem *p, const double *x)
{
    double v = 0.0;
    for (int j = 0; j < p->n; ++j) {
        if (p->lb)
            v = fmax(v, p->lb[j] - x[j]);
        if (p->ub)
            v = fmax(v, x[j] - p->ub[j]);
    }
    return v;
}

/* solve repeatedly for at least ~min_us of wall time (at most max_reps); the
 * time per solve goes to *t */
static int timed_solve(tlbf_qp_workspace *w, const tlbf_qp_problem *p, tlbf_qp_solution *s,
                       int max_reps, double min_us, double *t)
{
    tlbf_error err;
    double t0 = now_us();
    int rc = tlbf_qp_solve(w, p, s, &err);
    double t1 = now_us(), first = t1 - t0;
    int reps = 1;
    double total = first;
    if (max_reps > 1 && first < min_us) {
        int more = (int)(min_us / fmax(first, 0.05));
        if (more > max_reps - 1)
            more = max_reps - 1;
        double a = now_us();
        for (int k = 0; k < more; ++k)
            tlbf_qp_solve(w, p, s, &err);
        double b = now_us();
        if (more > 0) {
            /* the repeated runs (warm caches) are the measurement */
            *t = (b - a) / more;
            return rc;
        }
    }
    *t = total / reps;
    return rc;
}

static int mkdir_p(const char *dir, tlbf_error *err)
{
    char buf[4096];
    snprintf(buf, sizeof buf, "%s", dir);
    for (char *q = buf + 1; *q; ++q)
        if (*q == '/') {
            *q = '\0';
            mkdir(buf, 0777);
            *q = '/';
        }
    if (mkdir(buf, 0777) != 0 && errno != EEXIST)
        return tlbf_error_set(err, TLBF_EIO, "qpbench: cannot create directory '%s': %s", dir,
                              strerror(errno));
    return 0;
}

static FILE *open_out(const char *dir, const char *name, tlbf_error *err)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    if (!f)
        tlbf_error_set(err, TLBF_EIO, "qpbench: cannot write '%s': %s", path, strerror(errno));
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
    if (!f)
        return TLBF_EIO;
    fprintf(f, "muscles,equalities,solver,instances,feasible,success,success_rate,infeasible,"
               "infeasible_detected,worst_gap,median_gap,worst_kkt,worst_bound_violation,"
               "median_iterations,median_time_us,p95_time_us,ratio_to_ipopt,ratio_to_reference,"
               "raw_worst_gap,raw_median_gap,polished_fraction,trivial_fraction,median_polish_iterations\n");
    for (int k = 0; k < nr; ++k) {
        const tlbf_qp_bench_row *r = &rows[k];
        fprintf(f, "%d,%d,%s,%d,%d,%d,%.6f,%d,%d,%.3e,%.3e,%.3e,%.3e,%.1f,%.3f,%.3f,%.4g,%.4g,"
                   "%.3e,%.3e,%.4f,%.4f,%.1f\n",
                r->muscles, r->equalities, r->label, r->n_run,
                r->n_feasible, r->n_success, r->success_rate, r->n_infeasible,
                r->n_infeasible_ok, r->worst_gap, r->median_gap, r->worst_kkt,
                r->worst_bound_violation, r->median_iterations, r->median_time_us,
                r->p95_time_us, r->ratio_to_ipopt, r->ratio_to_reference, r->raw_worst_gap,
                r->raw_median_gap, r->polished_fraction, r->trivial_fraction,
                r->median_polish_iterations);
    }
    fclose(f);

    f = open_out(c->out_dir, "qpbench.json", err);
    if (!f)
        return TLBF_EIO;
    char b1[32], b2[32], b3[32], b4[32], b5[32], b6[32], b7[32], b8[32], b9[32];
    fprintf(f, "{\n  \"config\": {\"instances\": %d, \"ipopt_instances\": %d, \"seed\": %lu, "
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
                "\"median_polish_iterations\": %.1f}%s\n",
                r->muscles, r->equalities, r->label, r->n_run, r->n_feasible,
                r->n_success, jnum(b1, r->success_rate), r->n_infeasible, r->n_infeasible_ok,
                jnum(b2, r->worst_gap), jnum(b3, r->median_gap), jnum(b4, r->worst_kkt),
                jnum(b5, r->worst_bound_violation), r->median_iterations,
                jnum(b6, r->median_time_us), jnum(b7, r->p95_time_us), jnum(b8, r->ratio_to_ipopt),
                jnum(b9, r->ratio_to_reference), isfinite(r->raw_worst_gap) ? r->raw_worst_gap : -1.0,
                isfinite(r->raw_median_gap) ? r->raw_median_gap : -1.0, r->polished_fraction,
                r->trivial_fraction, r->median_polish_iterations, k + 1 < nr ? "," : "");
    }
    fprintf(f, "  ]\n}\n");
    fclose(f);

    f = open_out(c->out_dir, "qpbench.md", err);
    if (!f)
        return TLBF_EIO;
    fprintf(f, "| muscles | eq | solver | success | worst gap | worst KKT | infeasible found | "
               "median it | median us | p95 us | x Ipopt | x reference | sphere point gap "
               "(median / worst) | polish it (median) |\n"
               "|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|\n");
    for (int k = 0; k < nr; ++k) {
        const tlbf_qp_bench_row *r = &rows[k];
        char raw[64] = "-", pol[32] = "-";
        if (r->solver == TLBF_QP_SPHERE) {
            snprintf(raw, sizeof raw, "%.1e / %.1e", r->raw_median_gap, r->raw_worst_gap);
            snprintf(pol, sizeof pol, "%.0f", r->median_polish_iterations);
        }
        fprintf(f, "| %d | %d | %s | %d/%d | %.1e | %.1e | %d/%d | %.0f | %.1f | %.1f | %.3g | %.3g | %s | %s |\n",
                r->muscles, r->equalities, r->label, r->n_success, r->n_feasible, r->worst_gap,
                r->worst_kkt, r->n_infeasible_ok, r->n_infeasible, r->median_iterations,
                r->median_time_us, r->p95_time_us, r->ratio_to_ipopt, r->ratio_to_reference, raw,
                pol);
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
    char (*titles)[64] = bench_calloc((size_t)np, sizeof *titles, err);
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
                if (rows[k].equalities == c->equalities[e] && !strcmp(rows[k].label, bench_labels[s]) &&
                    rows[k].n_run > 0 && rows[k].median_time_us > 0) {
                    x[cnt] = rows[k].muscles;
                    y[cnt++] = log10(rows[k].median_time_us);
                }
            if (cnt == 0)
                continue;
            se->x = x;
            se->y = y;
            se->n = cnt;
            se->label = bench_labels[s];
            se->color = s + 1;
            se->style = 1;
            ++ns;
        }
        if (ns == 0)
            continue;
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
        rc = tlbf_plot_write(base, "QP solve time against problem size (same run)", used, panels,
                             0, 0, err);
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
    if (m < 8)
        return TLBF_QPF_TYPICAL;
    if (m < 13)
        return TLBF_QPF_ACTIVE;
    if (m < 15)
        return TLBF_QPF_DEGENERATE;
    if (m < 18)
        return TLBF_QPF_BADLY_SCALED;
    return TLBF_QPF_INFEASIBLE;
}

int tlbf_qp_bench_run(const tlbf_qp_bench_config *c, tlbf_qp_bench_row **rows_out, int *n_rows,
                      tlbf_error *err)
{
    *rows_out = NULL;
    *n_rows = 0;
    if (c->instances <= 0 || c->n_muscles <= 0 || c->n_equalities <= 0)
        return tlbf_error_set(err, TLBF_EINVAL, "qpbench: nothing to run (instances %d, %d sizes, "
                              "%d equality counts)", c->instances, c->n_muscles, c->n_equalities);
    for (int a = 0; a < c->n_muscles; ++a)
        if (c->muscles[a] < 2 || c->muscles[a] > 2000)
            return tlbf_error_set(err, TLBF_EINVAL, "qpbench: muscle count %d out of range [2, 2000]",
                                  c->muscles[a]);
    for (int a = 0; a < c->n_equalities; ++a)
        if (c->equalities[a] < 1)
            return tlbf_error_set(err, TLBF_EINVAL, "qpbench: equality count %d must be >= 1",
                                  c->equalities[a]);
    int rc = mkdir_p(c->out_dir, err);
    if (rc)
        return rc;
    /* small dense problems: OpenBLAS's worker threads only add latency (and
     * the machine is shared); every solver is timed single-threaded */
    openblas_set_num_threads(1);
    FILE *inst = open_out(c->out_dir, "qpbench_instances.csv", err);
    if (!inst)
        return TLBF_EIO;
    fprintf(inst, "muscles,equalities,instance,family,solver,status,objective,reference_objective,"
                  "gap,raw_gap,kkt_max,bound_violation,iterations,polish_iterations,polished,trivial,"
                  "time_us\n");
    int maxrows = c->n_muscles * c->n_equalities * NSOLV;
    tlbf_qp_bench_row *rows = bench_calloc((size_t)maxrows, sizeof *rows, err);
    const int N = c->instances, NI = c->ipopt_instances < N ? c->ipopt_instances : N;
    rec *recs = bench_calloc((size_t)N * NSOLV, sizeof *recs, err);
    double *tv = bench_calloc((size_t)N * 2 + 2, sizeof(double), err);
    if (!rows || !recs || !tv) {
        fclose(inst);
        free(rows);
        free(recs);
        free(tv);
        return TLBF_ENOMEM;
    }
    int nr = 0;
    for (int a = 0; a < c->n_muscles; ++a)
        for (int b = 0; b < c->n_equalities; ++b) {
            const int r = c->muscles[a], k = c->equalities[b];
            if (k >= r)
                continue; /* more equalities than muscles: not an effort QP */
            tlbf_qp_workspace *ws[NSOLV];
            tlbf_qp_options conv;
            tlbf_qp_options_default(&conv);
            conv.max_iter = 200;
            conv.tol = 1e-9;
            tlbf_qp_solution sol;
            memset(ws, 0, sizeof ws);
            rc = tlbf_qp_solution_alloc(&sol, r, 0, k, err);
            for (int s = 0; s < NSOLV && !rc; ++s)
                if (!(ws[s] = tlbf_qp_alloc(bench_solvers[s], r, 0, k, s == 1 ? &conv : NULL, err)))
                    rc = err ? err->code : TLBF_ENOMEM;
            memset(recs, 0, sizeof(rec) * (size_t)N * NSOLV);
            double *refobj = tv + N; /* reference objectives */
            for (int i = 0; i < N && !rc; ++i) {
                tlbf_qp_effort e;
                unsigned long seed = c->seed * 1000003UL + (unsigned long)r * 7919UL +
                                     (unsigned long)k * 104729UL + (unsigned long)i * 15485863UL;
                rc = tlbf_qp_effort_generate(&e, r, k, family_of(i), seed, err);
                if (rc)
                    break;
                /* the reference first (index 2) */
                for (int so = 0; so < NSOLV; ++so) {
                    int s = so == 0 ? REF : so <= REF ? so - 1 : so;
                    if (bench_solvers[s] == TLBF_QP_IPOPT && i >= NI)
                        continue;
                    rec *rr = &recs[(size_t)i * NSOLV + s];
                    double t;
                    int ipo = bench_solvers[s] == TLBF_QP_IPOPT;
                    timed_solve(ws[s], &e.p, &sol, ipo ? 1 : 200, ipo ? 0 : 2000.0, &t);
                    rr->ran = 1;
                    rr->status = sol.status;
                    rr->iters = sol.iterations;
                    rr->polished = sol.polished;
                    rr->polish_iters = sol.polish_iterations;
                    rr->trivial = sol.trivial;
                    rr->obj = sol.objective;
                    rr->raw_obj = sol.raw_objective;
                    rr->kkt = tlbf_qp_kkt_max(&sol.kkt);
                    rr->bviol = bound_violation(&e.p, sol.x);
                    rr->time_us = t;
                    if (s == REF)
                        refobj[i] = sol.status == TLBF_QP_OPTIMAL ? sol.objective : NAN;
                }
                for (int s = 0; s < NSOLV; ++s) {
                    rec *rr = &recs[(size_t)i * NSOLV + s];
                    if (!rr->ran)
                        continue;
                    double ref = refobj[i];
                    double gap = isnan(ref) ? NAN : fabs(rr->obj - ref) / fmax(fabs(ref), 1e-6);
                    double rgap = isnan(ref) ? NAN : fabs(rr->raw_obj - ref) / fmax(fabs(ref), 1e-6);
                    fprintf(inst, "%d,%d,%d,%s,%s,%s,%.17g,%.17g,%.3e,%.3e,%.3e,%.3e,%d,%d,%d,%d,%.3f\n",
                            r, k, i, tlbf_qp_family_name(e.family),
                            bench_labels[s],
                            tlbf_qp_status_name((tlbf_qp_status)rr->status), rr->obj, ref, gap, rgap,
                            rr->kkt, rr->bviol, rr->iters, rr->polish_iters, rr->polished,
                            rr->trivial, rr->time_us);
                }
                tlbf_qp_effort_free(&e);
            }
            /* summaries */
            for (int s = 0; s < NSOLV && !rc; ++s) {
                tlbf_qp_bench_row *row = &rows[nr++];
                memset(row, 0, sizeof *row);
                row->muscles = r;
                row->equalities = k;
                row->solver = bench_solvers[s];
                snprintf(row->label, sizeof row->label, "%s", bench_labels[s]);
                double *gaps = malloc(sizeof(double) * (size_t)N * 5 + 8);
                if (!gaps) {
                    rc = tlbf_error_set(err, TLBF_ENOMEM, "qpbench: out of memory");
                    break;
                }
                double *rg = gaps + N, *its = rg + N, *times = its + N, *pits = times + N;
                int ng = 0, nt = 0;
                row->worst_gap = row->worst_kkt = row->worst_bound_violation = 0.0;
                row->raw_worst_gap = 0.0;
                int npol = 0, ntriv = 0;
                for (int i = 0; i < N; ++i) {
                    rec *rr = &recs[(size_t)i * NSOLV + s];
                    if (!rr->ran)
                        continue;
                    row->n_run++;
                    times[nt] = rr->time_us;
                    pits[nt] = rr->polish_iters;
                    its[nt++] = rr->iters;
                    npol += rr->polished;
                    ntriv += rr->trivial;
                    double ref = refobj[i];
                    if (isnan(ref)) {
                        row->n_infeasible++;
                        if (rr->status == TLBF_QP_INFEASIBLE)
                            row->n_infeasible_ok++;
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
                    if (rr->status == TLBF_QP_OPTIMAL && gap <= 1e-9 && rr->kkt <= 1e-9)
                        row->n_success++;
                }
                row->success_rate = row->n_feasible ? (double)row->n_success / row->n_feasible : NAN;
                row->median_gap = quantile(gaps, ng, 0.5);
                row->raw_median_gap = quantile(rg, ng, 0.5);
                row->median_iterations = quantile(its, nt, 0.5);
                row->median_polish_iterations = quantile(pits, nt, 0.5);
                row->polished_fraction = nt ? (double)npol / nt : NAN;
                row->trivial_fraction = nt ? (double)ntriv / nt : NAN;
                double *tt = malloc(sizeof(double) * (size_t)nt + 8);
                if (tt) {
                    memcpy(tt, times, sizeof(double) * (size_t)nt);
                    row->median_time_us = quantile(tt, nt, 0.5);
                    row->p95_time_us = quantile(tt, nt, 0.95);
                    free(tt);
                }
                /* ratios on the same instances: reference (all), Ipopt (first NI) */
                int nref = 0, nip = 0;
                for (int i = 0; i < N; ++i) {
                    rec *rr = &recs[(size_t)i * NSOLV + s], *rf = &recs[(size_t)i * NSOLV + REF];
                    if (rr->ran && rf->ran) {
                        gaps[nref] = rr->time_us;
                        rg[nref++] = rf->time_us;
                    }
                }
                double m1 = quantile(gaps, nref, 0.5), m2 = quantile(rg, nref, 0.5);
                row->ratio_to_reference = m1 / m2;
                for (int i = 0; i < N; ++i) {
                    rec *rr = &recs[(size_t)i * NSOLV + s], *ri = &recs[(size_t)i * NSOLV + IPO];
                    if (rr->ran && ri->ran) {
                        gaps[nip] = rr->time_us;
                        rg[nip++] = ri->time_us;
                    }
                }
                m1 = quantile(gaps, nip, 0.5);
                m2 = quantile(rg, nip, 0.5);
                row->ratio_to_ipopt = nip ? m1 / m2 : NAN;
                free(gaps);
            }
            for (int s = 0; s < NSOLV; ++s)
                tlbf_qp_free(ws[s]);
            tlbf_qp_solution_free(&sol);
            if (rc)
                break;
        }
    fclose(inst);
    free(recs);
    free(tv);
    if (!rc)
        rc = write_outputs(c, rows, nr, err);
    if (!rc && c->write_plot)
        rc = write_plot(c, rows, nr, err);
    if (rc) {
        free(rows);
        return rc;
    }
    *rows_out = rows;
    *n_rows = nr;
    return 0;
}
