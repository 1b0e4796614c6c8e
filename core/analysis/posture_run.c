/* posture_run.c - a posture scenario's work units and the files written
 * from them (tlbf_analysis.h, "posture scenarios"; docs/prediction.md).
 *
 * Unit (target, load): put the hand on the target from the initial posture,
 * trace the family parameter over its samples by continuation (each sample
 * re-projected from its neighbour, upwards then downwards from the start),
 * one QP per sample, then search the whole manifold from the best sample.
 * A unit depends on nothing but its inputs, so any thread or rank computes
 * the same bits. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_analysis.h"

#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MIN_FIELDS 6 /* status, parameter, U, sampled parameter, sampled U, QPs */

long tlbf_posture_units(const tlbf_posture_scenario *sc)
{
    return (long)sc->n_targets * sc->n_loads;
}

int tlbf_posture_unit_values(const tlbf_posture_scenario *sc)
{
    return 3 * sc->samples + MIN_FIELDS + tlbf_system_n(sc->sys);
}

static double sample_value(const tlbf_posture_scenario *sc, int k)
{
    return sc->param_lo + (sc->param_hi - sc->param_lo) * k / (sc->samples - 1);
}

typedef struct unit_ctx {
    const tlbf_posture_scenario *sc;
    tlbf_posture *ws;
    const double *target;
    double load;
    double *v;      /* the unit's values */
    double *q_best; /* best sample's posture */
    double U_best;
    int k_best;
} unit_ctx;

/* Sample k from the posture q (in: its neighbour; out: the sample when it
 * was found, unchanged otherwise). */
static int sample(unit_ctx *c, int k, double *q, double *q_work, tlbf_error *err)
{
    int n = tlbf_posture_n(c->ws);
    double phi = sample_value(c->sc, k), *row = c->v + 3 * k;
    tlbf_error e;
    memcpy(q_work, q, (size_t)n * sizeof *q);
    row[0] = phi;
    int rc = tlbf_posture_project(c->ws, c->target, &phi, q_work, &e);
    if (rc == TLBF_EDIVERGED || rc == TLBF_ERANK) {
        row[2] = TLBF_POSTURE_OFF_MANIFOLD;
        return 0;
    }
    if (rc) return *err = e, rc;
    memcpy(q, q_work, (size_t)n * sizeof *q);
    if (!tlbf_posture_within_limits(c->ws, q, NULL)) {
        row[2] = TLBF_POSTURE_JOINT_LIMIT;
        return 0;
    }
    tlbf_effort_result res;
    tlbf_posture_status st;
    rc = tlbf_posture_effort(c->ws, q, c->load, NULL, &res, &st, &e);
    row[1] = res.U;
    row[2] = st;
    if (rc) return 0; /* a path or QP failure is that sample's status */
    if ((st == TLBF_POSTURE_OK || st == TLBF_POSTURE_BOUNDS_ACTIVE) && res.U < c->U_best) {
        c->U_best = res.U;
        c->k_best = k;
        memcpy(c->q_best, q, (size_t)n * sizeof *q);
    }
    return 0;
}

static int trace_family(unit_ctx *c, const double *q_start, double *q, double *q_work,
                        tlbf_error *err)
{
    const tlbf_posture_scenario *sc = c->sc;
    int n = tlbf_posture_n(c->ws), rc = 0;
    double phi0;
    rc = tlbf_posture_parameter_value(c->ws, q_start, &phi0, err);
    if (rc) return rc;
    double t = (phi0 - sc->param_lo) / (sc->param_hi - sc->param_lo) * (sc->samples - 1);
    int k0 = (int)floor(t + 0.5);
    if (k0 < 0) k0 = 0;
    if (k0 > sc->samples - 1) k0 = sc->samples - 1;
    memcpy(q, q_start, (size_t)n * sizeof *q);
    for (int k = k0; !rc && k < sc->samples; ++k)
        rc = sample(c, k, q, q_work, err);
    memcpy(q, q_start, (size_t)n * sizeof *q);
    for (int k = k0 - 1; !rc && k >= 0; --k)
        rc = sample(c, k, q, q_work, err);
    return rc;
}

static void fill_failed_unit(const tlbf_posture_scenario *sc, double *v, tlbf_posture_status st)
{
    for (int k = 0; k < sc->samples; ++k) {
        v[3 * k] = sample_value(sc, k);
        v[3 * k + 1] = NAN;
        v[3 * k + 2] = st;
    }
    v[3 * sc->samples] = st;
}

static int run_unit(void *user, void *worker, long unit, tlbf_sweep_unit *out, tlbf_error *err)
{
    const tlbf_posture_scenario *sc = user;
    tlbf_posture *ws = worker;
    int n = tlbf_system_n(sc->sys), nv = tlbf_posture_unit_values(sc);
    int t = (int)(unit / sc->n_loads), l = (int)(unit % sc->n_loads);
    out->n = nv;
    out->values = malloc((size_t)nv * sizeof *out->values);
    double *buf = malloc(4 * (size_t)n * sizeof *buf);
    if (!out->values || !buf) {
        free(buf);
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (posture unit)");
    }
    for (int i = 0; i < nv; ++i)
        out->values[i] = NAN;
    double *q_start = buf, *q = buf + n, *q_work = buf + 2 * n, *q_best = buf + 3 * n;
    unit_ctx c = {.sc = sc,
                  .ws = ws,
                  .target = sc->targets + 3 * t,
                  .load = sc->loads[l],
                  .v = out->values,
                  .q_best = q_best,
                  .U_best = INFINITY,
                  .k_best = -1};
    memcpy(q_start, sc->q0, (size_t)n * sizeof *q_start);
    int rc = tlbf_posture_project(ws, c.target, NULL, q_start, err);
    if (rc) {
        fill_failed_unit(sc, out->values, TLBF_POSTURE_UNREACHABLE);
        free(buf);
        return tlbf_error_prefix(err, "target %d (%.4g, %.4g, %.4g) m: unreachable: ", t,
                                 c.target[0], c.target[1], c.target[2]);
    }
    rc = trace_family(&c, q_start, q, q_work, err);
    double *m = out->values + 3 * sc->samples;
    if (!rc && c.k_best < 0) {
        m[0] = TLBF_POSTURE_INFEASIBLE;
        m[2] = INFINITY;
        m[4] = INFINITY;
        rc = tlbf_error_set(err, TLBF_EINFEASIBLE,
                            "target %d, load %g kg: no sampled posture has a finite effort "
                            "(every sample's status is in effort.csv)",
                            t, c.load);
    } else if (!rc) {
        int evals = 0;
        double U = c.U_best;
        m[3] = out->values[3 * c.k_best];
        m[4] = c.U_best;
        rc = tlbf_posture_minimize(ws, c.target, c.load, sc->search_step, q_best, &U, &evals, err);
        double phi = NAN;
        if (!rc) rc = tlbf_posture_parameter_value(ws, q_best, &phi, err);
        tlbf_effort_result res;
        tlbf_posture_status st = TLBF_POSTURE_QP_FAILED;
        if (!rc) rc = tlbf_posture_effort(ws, q_best, c.load, NULL, &res, &st, err);
        m[0] = st;
        m[1] = phi;
        m[2] = U;
        m[5] = evals;
        memcpy(m + MIN_FIELDS, q_best, (size_t)n * sizeof *q_best);
        if (rc) tlbf_error_prefix(err, "target %d, load %g kg: manifold search: ", t, c.load);
    }
    free(buf);
    return rc;
}

static int worker_create(void *user, void **worker, tlbf_error *err)
{
    const tlbf_posture_scenario *sc = user;
    return tlbf_posture_create(sc->sys, &sc->opt, (tlbf_posture **)worker, err);
}

static void worker_free(void *user, void *worker)
{
    (void)user;
    tlbf_posture_free(worker);
}

void tlbf_posture_sweep_ops(const tlbf_posture_scenario *sc, tlbf_sweep_ops *ops)
{
    ops->user = (void *)sc;
    ops->worker_create = worker_create;
    ops->worker_free = worker_free;
    ops->run = run_unit;
}

/* FNV-1a over a file's bytes (a fingerprint, not a security measure). */
static int hash_file(const char *path, unsigned long long *h, tlbf_error *err)
{
    FILE *f = fopen(path, "rb");
    if (!f) return tlbf_error_set(err, TLBF_EIO, "%s: cannot open: %s", path, strerror(errno));
    int ch;
    while ((ch = fgetc(f)) != EOF) {
        *h ^= (unsigned char)ch;
        *h *= 1099511628211ULL;
    }
    fclose(f);
    return 0;
}

int tlbf_posture_signature(const tlbf_posture_scenario *sc, char *buf, size_t size, tlbf_error *err)
{
    unsigned long long h = 1469598103934665603ULL;
    int rc = hash_file(sc->source, &h, err);
    if (!rc) rc = hash_file(sc->model_path, &h, err);
    if (!rc)
        snprintf(buf, size, "posture %s units %ld values %d fnv1a %016llx", sc->name,
                 tlbf_posture_units(sc), tlbf_posture_unit_values(sc), h);
    return rc;
}
