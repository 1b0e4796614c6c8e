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
#include "sweep_internal.h"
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
    /* as tlbf_posture_trace computes them: the ends exact, 0.3 not 0.30000000000000004 */
    return (sc->param_lo * (sc->samples - 1 - k) + sc->param_hi * k) / (sc->samples - 1);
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

/* U at every sample found; the best one's index (-1: none finite). */
static int sample_efforts(const tlbf_posture_scenario *sc, tlbf_posture *ws, double load,
                          const double *Q, const tlbf_posture_status *found, double *v)
{
    int n = tlbf_system_n(sc->sys), best = -1;
    for (int k = 0; k < sc->samples; ++k) {
        double *row = v + 3 * k;
        row[0] = sample_value(sc, k);
        row[2] = found[k];
        if (found[k] != TLBF_POSTURE_OK) continue;
        tlbf_effort_result res;
        tlbf_posture_status st;
        tlbf_error e;
        tlbf_posture_effort(ws, Q + (size_t)n * k, load, NULL, &res, &st, &e);
        row[1] = res.U; /* a path or QP failure is that sample's status */
        row[2] = st;
        if ((st == TLBF_POSTURE_OK || st == TLBF_POSTURE_BOUNDS_ACTIVE) &&
            (best < 0 || res.U < v[3 * best + 1]))
            best = k;
    }
    return best;
}

static int run_unit(void *user, void *worker, long unit, tlbf_sweep_unit *out, tlbf_error *err)
{
    const tlbf_posture_scenario *sc = user;
    tlbf_posture *ws = worker;
    int n = tlbf_system_n(sc->sys), nv = tlbf_posture_unit_values(sc), K = sc->samples;
    int t = (int)(unit / sc->n_loads), l = (int)(unit % sc->n_loads);
    const double *target = sc->targets + 3 * t;
    double load = sc->loads[l];
    out->n = nv;
    out->values = malloc((size_t)nv * sizeof *out->values);
    double *Q = malloc((size_t)(K + 1) * n * sizeof *Q);
    tlbf_posture_status *found = malloc((size_t)K * sizeof *found);
    if (!out->values || !Q || !found) {
        free(Q);
        free(found);
        return tlbf_error_set(err, TLBF_ENOMEM, "out of memory (posture unit)");
    }
    for (int i = 0; i < nv; ++i)
        out->values[i] = NAN;
    double *q = Q + (size_t)K * n, *m = out->values + 3 * K;
    memcpy(q, sc->q0, (size_t)n * sizeof *q);
    int rc = tlbf_posture_project(ws, target, NULL, q, err);
    if (rc) {
        fill_failed_unit(sc, out->values, TLBF_POSTURE_UNREACHABLE);
        tlbf_error_prefix(err, "target %d (%.4g, %.4g, %.4g) m: unreachable: ", t, target[0],
                          target[1], target[2]);
    }
    if (!rc) rc = tlbf_posture_trace(ws, target, sc->param_lo, sc->param_hi, K, q, Q, found, err);
    int best = rc ? -1 : sample_efforts(sc, ws, load, Q, found, out->values);
    if (!rc && best < 0) {
        m[0] = TLBF_POSTURE_INFEASIBLE;
        m[2] = m[4] = INFINITY;
        rc = tlbf_error_set(err, TLBF_EINFEASIBLE,
                            "target %d, load %g kg: no sampled posture has a finite effort "
                            "(each sample's status is in effort.csv)",
                            t, load);
    } else if (!rc) {
        int evals = 0;
        double U = out->values[3 * best + 1], phi = NAN;
        m[3] = out->values[3 * best];
        m[4] = U;
        memcpy(q, Q + (size_t)n * best, (size_t)n * sizeof *q);
        rc = tlbf_posture_minimize(ws, target, load, sc->search_step, q, &U, &evals, err);
        if (!rc) rc = tlbf_posture_parameter_value(ws, q, &phi, err);
        tlbf_effort_result res;
        tlbf_posture_status st = TLBF_POSTURE_QP_FAILED;
        if (!rc) rc = tlbf_posture_effort(ws, q, load, NULL, &res, &st, err);
        m[0] = st;
        m[1] = phi;
        m[2] = U;
        m[5] = evals;
        memcpy(m + MIN_FIELDS, q, (size_t)n * sizeof *q);
        if (rc) tlbf_error_prefix(err, "target %d, load %g kg: manifold search: ", t, load);
    }
    free(Q);
    free(found);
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

int tlbf_posture_signature(const tlbf_posture_scenario *sc, char *buf, size_t size, tlbf_error *err)
{
    unsigned long long h = SWEEP_HASH_START;
    int rc = sweep_hash_file(sc->source, &h, err);
    if (!rc) rc = sweep_hash_file(sc->model_path, &h, err);
    if (!rc)
        snprintf(buf, size, "posture %s units %ld values %d fnv1a %016llx", sc->name,
                 tlbf_posture_units(sc), tlbf_posture_unit_values(sc), h);
    return rc;
}
