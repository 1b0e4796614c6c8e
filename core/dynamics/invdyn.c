/* invdyn.c - inverse dynamics over a motion, OpenSim's pipeline (see
 * tlbf_dynamics.h for the steps and docs/validation.md for the comparison
 * with OpenSim's own results). */
#include "tlbf_dynamics.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_bspline.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_vector.h>
#include <lapacke.h>

/* OpenSim's Storage::MAX_RESAMPLE_SIZE: a resampling grid is never finer
 * than this many samples. */
#define TLBF_MAX_RESAMPLE_SIZE 100000

static const double PI = 3.14159265358979323846;

/* ------------------------------------------------------ signal processing */

int tlbf_signal_pad(int n, const double *x, int pad, double *out, tlbf_error *err)
{
    if (n < 1 || pad < 0 || pad >= n)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "signal pad: %d points cannot be padded by %d (needs pad < n)", n,
                              pad);
    /* Prepend x[pad], ..., x[1] reflected about x[0]; append x[n-2], ...
     * reflected about x[n-1] (OpenSim's Signal::Pad). */
    for (int i = 0, j = pad; i < pad; ++i, --j) out[i] = 2.0 * x[0] - x[j];
    memcpy(out + pad, x, (size_t)n * sizeof *x);
    for (int i = pad + n, j = n - 2; i < 2 * pad + n; ++i, --j) out[i] = 2.0 * x[n - 1] - x[j];
    return TLBF_OK;
}

/* OpenSim's Signal::LowpassIIR, re-derived: the 3rd-order Butterworth
 * prototype 1/((s+1)(s^2+s+1)) through the bilinear transform with the
 * cut-off pre-warped, wa = tan(pi fc dt). Written by hand because the
 * comparison with OpenSim needs this exact recursion and its start-up
 * (first three samples copied), which no packaged filter reproduces. */
int tlbf_signal_lowpass_iir(double dt, double fc, int n, const double *x, double *y,
                            tlbf_error *err)
{
    if (!(dt > 0) || !isfinite(dt))
        return tlbf_error_set(err, TLBF_EINVAL, "low-pass filter: sample interval %g s", dt);
    if (!(fc > 0) || !isfinite(fc))
        return tlbf_error_set(err, TLBF_EINVAL, "low-pass filter: cut-off frequency %g Hz", fc);
    if (n < 4)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "low-pass filter: %d samples (at least 4 are needed)", n);
    double fs = 1.0 / dt;
    if (fc >= 0.5 * fs) fc = 0.49 * fs; /* as OpenSim does (it warns) */
    double wa = tan(PI * fc * dt);
    double wa2 = wa * wa, wa3 = wa2 * wa;
    double den = (wa + 1.0) * (wa2 + wa + 1.0);
    double a0 = wa3 / den, a1 = 3.0 * wa3 / den;
    double b1 = (3.0 * wa3 + 2.0 * wa2 - 2.0 * wa - 3.0) / den;
    double b2 = (3.0 * wa3 - 2.0 * wa2 - 2.0 * wa + 3.0) / den;
    double b3 = (wa - 1.0) * (wa2 - wa + 1.0) / den;

    double *r = malloc(2 * (size_t)n * sizeof *r);
    if (!r) return tlbf_error_set(err, TLBF_ENOMEM, "low-pass filter: out of memory");
    double *f2 = r + n;
    /* forward pass into y */
    for (int i = 0; i < 3; ++i) y[i] = x[i];
    for (int i = 3; i < n; ++i)
        y[i] = a0 * x[i] + a1 * x[i - 1] + a1 * x[i - 2] + a0 * x[i - 3] - b1 * y[i - 1] -
               b2 * y[i - 2] - b3 * y[i - 3];
    /* backward pass: the same recursion over the reversed forward output */
    for (int i = 0; i < n; ++i) r[i] = y[n - 1 - i];
    for (int i = 0; i < 3; ++i) f2[i] = r[i];
    for (int i = 3; i < n; ++i)
        f2[i] = a0 * r[i] + a1 * r[i - 1] + a1 * r[i - 2] + a0 * r[i - 3] - b1 * f2[i - 1] -
                b2 * f2[i - 2] - b3 * f2[i - 3];
    for (int i = 0; i < n; ++i) y[i] = f2[n - 1 - i];
    free(r);
    return TLBF_OK;
}

/* ------------------------------------------------ natural quintic spline */

enum { QK = 6 }; /* B-spline order (degree 5) */

int tlbf_quintic_spline_fit(tlbf_quintic_spline *s, int n, const double *x, const double *y,
                            tlbf_error *err)
{
    memset(s, 0, sizeof *s);
    if (n < QK)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "quintic spline: %d points (at least %d are needed)", n, QK);
    for (int i = 0; i < n; ++i) {
        if (!isfinite(x[i]) || !isfinite(y[i]))
            return tlbf_error_set(err, TLBF_ENUMERIC, "quintic spline: point %d is not finite",
                                  i);
        if (i > 0 && !(x[i] > x[i - 1]))
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "quintic spline: knots not increasing at %d (%.17g after %.17g)",
                                  i, x[i], x[i - 1]);
    }

    gsl_error_handler_t *old_handler = gsl_set_error_handler_off();
    int rc = TLBF_OK;
    const int N = n + 4;               /* number of B-spline coefficients */
    const int kl = 5, ku = 5, ldab = 2 * kl + ku + 1;
    gsl_bspline_workspace *bw = gsl_bspline_alloc(QK, (size_t)n);
    gsl_vector *brk = gsl_vector_alloc((size_t)n);
    gsl_matrix *dB = gsl_matrix_alloc(QK, QK);
    double *ab = calloc((size_t)ldab * (size_t)N, sizeof *ab);
    double *rhs = calloc((size_t)N, sizeof *rhs);
    lapack_int *ipiv = malloc((size_t)N * sizeof *ipiv);
    s->x = malloc((size_t)n * sizeof *s->x);
    s->c = malloc((size_t)(n - 1) * QK * sizeof *s->c);
    if (!bw || !brk || !dB || !ab || !rhs || !ipiv || !s->x || !s->c) {
        rc = tlbf_error_set(err, TLBF_ENOMEM, "quintic spline: out of memory (%d points)", n);
        goto done;
    }
    for (int i = 0; i < n; ++i) gsl_vector_set(brk, (size_t)i, x[i]);
    if (gsl_bspline_knots(brk, bw)) {
        rc = tlbf_error_set(err, TLBF_ENUMERIC, "quintic spline: GSL rejected the knots");
        goto done;
    }

    /* Collocation rows: f'''(x0) = f''''(x0) = 0, f(x_i) = y_i, then
     * f'''(x_n-1) = f''''(x_n-1) = 0. Row r touches columns within [r-5, r+5]. */
#define AB(i, j) ab[(size_t)(kl + ku + (i) - (j)) + (size_t)(j) * (size_t)ldab]
    for (int r = 0; r < N; ++r) {
        double at;
        int order;
        if (r < 2) {
            at = x[0];
            order = 3 + r;
        } else if (r < n + 2) {
            at = x[r - 2];
            order = 0;
        } else {
            at = x[n - 1];
            order = 3 + (r - n - 2);
        }
        size_t i0, i1;
        if (gsl_bspline_deriv_eval_nonzero(at, (size_t)order, dB, &i0, &i1, bw)) {
            rc = tlbf_error_set(err, TLBF_ENUMERIC, "quintic spline: B-spline evaluation failed");
            goto done;
        }
        for (size_t j = i0; j <= i1; ++j) {
            int col = (int)j;
            if (col - r > ku || r - col > kl) {
                rc = tlbf_error_set(err, TLBF_ENUMERIC, "quintic spline: band overflow");
                goto done;
            }
            AB(r, col) = gsl_matrix_get(dB, j - i0, (size_t)order);
        }
        rhs[r] = order == 0 ? y[r - 2] : 0.0;
    }
#undef AB
    lapack_int info = LAPACKE_dgbsv(LAPACK_COL_MAJOR, N, kl, ku, 1, ab, ldab, ipiv, rhs, N);
    if (info != 0) {
        rc = tlbf_error_set(err, TLBF_ENUMERIC, "quintic spline: collocation system singular "
                                                "(LAPACKE_dgbsv info %d)",
                            (int)info);
        goto done;
    }

    /* Taylor coefficients about each interval's midpoint, from the B-spline
     * form (evaluated away from knots, so each piece is unambiguous). */
    for (int j = 0; j < n - 1; ++j) {
        double m = 0.5 * (x[j] + x[j + 1]);
        size_t i0, i1;
        if (gsl_bspline_deriv_eval_nonzero(m, QK - 1, dB, &i0, &i1, bw)) {
            rc = tlbf_error_set(err, TLBF_ENUMERIC, "quintic spline: B-spline evaluation failed");
            goto done;
        }
        double fact = 1.0;
        for (int p = 0; p < QK; ++p) {
            double v = 0.0;
            for (size_t b = i0; b <= i1; ++b) v += rhs[b] * gsl_matrix_get(dB, b - i0, (size_t)p);
            if (p > 0) fact *= p;
            s->c[(size_t)j * QK + (size_t)p] = v / fact;
        }
    }
    memcpy(s->x, x, (size_t)n * sizeof *x);
    s->n = n;

done:
    gsl_set_error_handler(old_handler);
    gsl_bspline_free(bw);
    gsl_vector_free(brk);
    gsl_matrix_free(dB);
    free(ab);
    free(rhs);
    free(ipiv);
    if (rc) tlbf_quintic_spline_free(s);
    return rc;
}

double tlbf_quintic_spline_eval(const tlbf_quintic_spline *s, double t, int deriv)
{
    if (s->n < 2 || deriv < 0) return NAN;
    if (deriv >= QK) return 0.0;
    /* interval j with x[j] <= t < x[j+1], clamped to the end pieces */
    int lo = 0, hi = s->n - 1;
    if (t <= s->x[0]) hi = 1;
    else if (t >= s->x[s->n - 1]) lo = s->n - 2;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (t < s->x[mid]) hi = mid;
        else lo = mid;
    }
    const double *c = s->c + (size_t)lo * QK;
    double d = t - 0.5 * (s->x[lo] + s->x[lo + 1]);
    /* d^deriv/dt^deriv of sum_p c_p d^p, by Horner */
    double v = 0.0;
    for (int p = QK - 1; p >= deriv; --p) {
        double f = 1.0;
        for (int k = 0; k < deriv; ++k) f *= (double)(p - k);
        v = v * d + f * c[p];
    }
    return v;
}

void tlbf_quintic_spline_free(tlbf_quintic_spline *s)
{
    if (!s) return;
    free(s->x);
    free(s->c);
    memset(s, 0, sizeof *s);
}

/* ------------------------------------------------ motion to kinematics */

void tlbf_kinematics_free(tlbf_kinematics *k)
{
    if (!k) return;
    free(k->time);
    free(k->q);
    free(k->qd);
    free(k->qdd);
    memset(k, 0, sizeof *k);
}

/* Last index i with grid[i] <= t (0 if none): OpenSim's Storage::findIndex. */
static int find_index(const double *grid, int n, double t)
{
    int i = 0;
    while (i < n && !(t < grid[i])) ++i;
    return i > 0 ? i - 1 : 0;
}

int tlbf_invdyn_kinematics(const tlbf_table *motion, int n, const int *columns,
                           const int *rotational, const tlbf_invdyn_options *opt,
                           tlbf_kinematics *kin, tlbf_error *err)
{
    memset(kin, 0, sizeof *kin);
    const int nr = motion->n_rows;
    const int filter = opt && isfinite(opt->lowpass_hz) && opt->lowpass_hz > 0;
    const int min_rows = QK;
    if (nr < min_rows)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "motion '%s': %d rows; differentiating it needs at least %d",
                              motion->name ? motion->name : "", nr, min_rows);
    for (int i = 0; i < n; ++i)
        if (columns[i] < 0 || columns[i] >= motion->n_cols)
            return tlbf_error_set(err, TLBF_EINVAL, "motion: column index %d out of range",
                                  columns[i]);

    int rc = TLBF_OK;
    int ng = 0;                 /* grid size */
    double *grid = NULL;        /* times of the processed signal */
    double *sig = NULL;         /* n columns x ng, column-major (signal i at sig + i*ng) */
    double *col = NULL, *tmp = NULL;
    tlbf_quintic_spline sp = {0};
    int k0 = 0, k1 = nr - 1;    /* output = grid[k0..k1] */

    col = malloc((size_t)nr * sizeof *col);
    if (!col) goto nomem;

    if (!filter) {
        ng = nr;
        grid = malloc((size_t)ng * sizeof *grid);
        sig = malloc((size_t)ng * (size_t)(n ? n : 1) * sizeof *sig);
        if (!grid || !sig) goto nomem;
        memcpy(grid, motion->time, (size_t)nr * sizeof *grid);
        for (int i = 0; i < n; ++i)
            for (int r = 0; r < nr; ++r)
                sig[(size_t)i * ng + r] = motion->data[(size_t)r * motion->n_cols + columns[i]];
    } else {
        /* Storage::pad(size/2): time and every column reflected and negated. */
        int pad = nr / 2;
        int np = nr + 2 * pad;
        double *pt = malloc((size_t)np * sizeof *pt);
        double *pv = malloc((size_t)np * (size_t)(n ? n : 1) * sizeof *pv);
        if (!pt || !pv) {
            free(pt);
            free(pv);
            goto nomem;
        }
        tlbf_signal_pad(nr, motion->time, pad, pt, NULL);
        for (int i = 0; i < n; ++i) {
            for (int r = 0; r < nr; ++r)
                col[r] = motion->data[(size_t)r * motion->n_cols + columns[i]];
            tlbf_signal_pad(nr, col, pad, pv + (size_t)i * np, NULL);
        }
        /* Storage::lowpassIIR: resample on the smallest step when the steps
         * are not uniform (the printed times of a .mot never are exactly). */
        double dtmin = INFINITY;
        for (int r = 1; r < np; ++r)
            if (pt[r] - pt[r - 1] < dtmin) dtmin = pt[r] - pt[r - 1];
        double avg = (pt[np - 1] - pt[0]) / (np - 1);
        if (!(dtmin > DBL_EPSILON)) {
            free(pt);
            free(pv);
            rc = tlbf_error_set(err, TLBF_EINVAL,
                                "motion '%s': time steps too small to resample (%g s)",
                                motion->name ? motion->name : "", dtmin);
            goto done;
        }
        if (avg - dtmin > DBL_EPSILON) {
            double range = pt[np - 1] - pt[0];
            if (range / dtmin > TLBF_MAX_RESAMPLE_SIZE) dtmin = range / TLBF_MAX_RESAMPLE_SIZE;
            /* GCVSplineSet::constructStorage: x = first; x <= last; x += dt */
            int cap = 10 + (int)(range / dtmin);
            grid = malloc((size_t)cap * sizeof *grid);
            if (!grid) {
                free(pt);
                free(pv);
                goto nomem;
            }
            for (double t = pt[0]; t <= pt[np - 1] && ng < cap; t += dtmin) grid[ng++] = t;
            sig = malloc((size_t)ng * (size_t)(n ? n : 1) * sizeof *sig);
            if (!sig) {
                free(pt);
                free(pv);
                goto nomem;
            }
            for (int i = 0; i < n; ++i) {
                rc = tlbf_quintic_spline_fit(&sp, np, pt, pv + (size_t)i * np, err);
                if (rc) {
                    free(pt);
                    free(pv);
                    goto done;
                }
                for (int k = 0; k < ng; ++k)
                    sig[(size_t)i * ng + k] = tlbf_quintic_spline_eval(&sp, grid[k], 0);
                tlbf_quintic_spline_free(&sp);
            }
            free(pt);
            free(pv);
        } else {
            ng = np;
            grid = pt;
            sig = pv;
        }
        tmp = malloc((size_t)ng * sizeof *tmp);
        if (!tmp) goto nomem;
        for (int i = 0; i < n; ++i) {
            double *s = sig + (size_t)i * ng;
            rc = tlbf_signal_lowpass_iir(dtmin, opt->lowpass_hz, ng, s, tmp, err);
            if (rc) goto done;
            memcpy(s, tmp, (size_t)ng * sizeof *tmp);
        }
        /* InverseDynamicsTool: the samples of the processed storage inside
         * the motion's time range, from the last one at or before its start. */
        k0 = find_index(grid, ng, motion->time[0]);
        k1 = find_index(grid, ng, motion->time[nr - 1]);
    }

    /* degrees to radians (after filtering, as OpenSim; the filter is linear) */
    if (motion->in_degrees)
        for (int i = 0; i < n; ++i)
            if (rotational[i])
                for (int k = 0; k < ng; ++k) sig[(size_t)i * ng + k] *= PI / 180.0;

    kin->n_times = k1 - k0 + 1;
    kin->n_coords = n;
    size_t nn = (size_t)kin->n_times * (size_t)(n ? n : 1);
    kin->time = malloc((size_t)kin->n_times * sizeof *kin->time);
    kin->q = malloc(nn * sizeof *kin->q);
    kin->qd = malloc(nn * sizeof *kin->qd);
    kin->qdd = malloc(nn * sizeof *kin->qdd);
    if (!kin->time || !kin->q || !kin->qd || !kin->qdd) goto nomem;
    for (int k = k0; k <= k1; ++k) kin->time[k - k0] = grid[k];
    for (int i = 0; i < n; ++i) {
        rc = tlbf_quintic_spline_fit(&sp, ng, grid, sig + (size_t)i * ng, err);
        if (rc) goto done;
        for (int k = k0; k <= k1; ++k) {
            size_t at = (size_t)(k - k0) * (size_t)n + (size_t)i;
            kin->q[at] = tlbf_quintic_spline_eval(&sp, grid[k], 0);
            kin->qd[at] = tlbf_quintic_spline_eval(&sp, grid[k], 1);
            kin->qdd[at] = tlbf_quintic_spline_eval(&sp, grid[k], 2);
        }
        tlbf_quintic_spline_free(&sp);
    }
    goto done;

nomem:
    rc = tlbf_error_set(err, TLBF_ENOMEM, "inverse dynamics: out of memory (%d rows)", nr);
done:
    tlbf_quintic_spline_free(&sp);
    free(grid);
    free(sig);
    free(col);
    free(tmp);
    if (rc) tlbf_kinematics_free(kin);
    return rc;
}

/* --------------------------------------------------- inverse dynamics */

static int add_note(tlbf_notes *notes, const char *text)
{
    if (!notes) return TLBF_OK;
    char **nl = realloc(notes->lines, (size_t)(notes->count + 1) * sizeof *nl);
    if (!nl) return TLBF_ENOMEM;
    notes->lines = nl;
    size_t len = strlen(text);
    nl[notes->count] = malloc(len + 1);
    if (!nl[notes->count]) return TLBF_ENOMEM;
    memcpy(nl[notes->count], text, len + 1);
    notes->count++;
    return TLBF_OK;
}

/* Column of `name`: an exact label, or an OpenSim 4 state label
 * ".../<name>/value". */
static int find_column(const tlbf_table *m, const char *name)
{
    int c = tlbf_table_find(m, name);
    if (c >= 0) return c;
    size_t ln = strlen(name);
    for (c = 0; c < m->n_cols; ++c) {
        const char *l = m->labels[c];
        size_t ll = strlen(l);
        if (ll > ln + 7 && strcmp(l + ll - 6, "/value") == 0 && l[ll - 7 - ln] == '/' &&
            strncmp(l + ll - 6 - ln, name, ln) == 0)
            return c;
    }
    return -1;
}

/* Append s to a growing message buffer (truncating politely). */
static void cat_name(char *buf, size_t size, const char *s)
{
    size_t len = strlen(buf);
    if (len + 8 >= size) return;
    snprintf(buf + len, size - len, "%s'%s'", len ? ", " : "", s);
}

int tlbf_invdyn_run(const tlbf_system *sys, const tlbf_table *motion,
                    const tlbf_invdyn_options *opt, tlbf_table *out, tlbf_notes *notes,
                    tlbf_error *err)
{
    memset(out, 0, sizeof *out);
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    const int n = tlbf_system_n(sys);
    const char *mname = opt && opt->source ? opt->source
                        : motion->name && motion->name[0] ? motion->name : "motion";
    int rc = TLBF_OK;
    int *cols = calloc((size_t)(n ? n : 1), sizeof *cols);
    int *rot = calloc((size_t)(n ? n : 1), sizeof *rot);
    int *used = calloc((size_t)(motion->n_cols ? motion->n_cols : 1), sizeof *used);
    char **labels = calloc((size_t)(n ? n : 1), sizeof *labels);
    double *tau = malloc((size_t)(n ? n : 1) * sizeof *tau);
    tlbf_kinematics kin = {0};
    tlbf_state *st = NULL;
    char list[700] = "";
    int n_missing = 0;
    if (!cols || !rot || !used || !labels || !tau) {
        rc = tlbf_error_set(err, TLBF_ENOMEM, "inverse dynamics: out of memory");
        goto done;
    }

    /* ---- match coordinates to columns */
    for (int i = 0; i < n; ++i) {
        const tlbf_coordinate_desc *c = &d->coords[tlbf_system_coordinate_desc(sys, i)];
        cols[i] = find_column(motion, c->name);
        rot[i] = c->motion != TLBF_MOTION_TRANSLATIONAL;
        if (cols[i] < 0) {
            cat_name(list, sizeof list, c->name);
            n_missing++;
        } else {
            used[cols[i]] = 1;
        }
    }
    if (n_missing) {
        rc = tlbf_error_set(err, TLBF_EINVAL,
                            "%s: the motion lacks %d of the model's %d unlocked coordinates: %s",
                            mname, n_missing, n, list);
        goto done;
    }
    for (int j = 0; j < d->n_coords; ++j) {
        const tlbf_coordinate_desc *c = &d->coords[j];
        if (!c->locked) continue;
        int cc = find_column(motion, c->name);
        if (cc < 0) continue;
        used[cc] = 1;
        double scale = (motion->in_degrees && c->motion != TLBF_MOTION_TRANSLATIONAL)
                           ? PI / 180.0 : 1.0;
        for (int r = 0; r < motion->n_rows; ++r) {
            double v = motion->data[(size_t)r * motion->n_cols + cc] * scale;
            /* 1e-6: the motion's printed precision (8 digits in degrees) */
            if (!(fabs(v - c->default_value) <= 1e-6 * (1.0 + fabs(c->default_value)))) {
                rc = tlbf_error_set(err, TLBF_EINVAL,
                                    "%s: coordinate '%s' is locked at %.10g in the model, but "
                                    "the motion moves it (time %.10g: %.10g%s); unlock it or "
                                    "drop the column",
                                    mname, c->name, c->default_value, motion->time[r],
                                    motion->data[(size_t)r * motion->n_cols + cc],
                                    scale != 1.0 ? " deg" : "");
                goto done;
            }
        }
        char note[512];
        snprintf(note, sizeof note, "%s: column '%s' holds a locked coordinate at its locked "
                                    "value: ignored", mname, c->name);
        if (add_note(notes, note)) goto nomem;
    }
    list[0] = '\0';
    int n_extra = 0;
    for (int c = 0; c < motion->n_cols; ++c)
        if (!used[c]) {
            cat_name(list, sizeof list, motion->labels[c]);
            n_extra++;
        }
    if (n_extra) {
        char note[900];
        snprintf(note, sizeof note, "%s: %d column%s ignored: %s", mname, n_extra,
                 n_extra > 1 ? "s are not model coordinates," : " is not a model coordinate,", list);
        if (add_note(notes, note)) goto nomem;
    }

    /* ---- kinematics, then tau at every sample */
    rc = tlbf_invdyn_kinematics(motion, n, cols, rot, opt, &kin, err);
    if (rc) {
        tlbf_error_prefix(err, "%s: ", mname);
        goto done;
    }
    for (int i = 0; i < n; ++i) {
        const tlbf_coordinate_desc *c = &d->coords[tlbf_system_coordinate_desc(sys, i)];
        size_t len = strlen(c->name);
        labels[i] = malloc(len + 8);
        if (!labels[i]) goto nomem;
        /* OpenSim: "_moment" for Rotational coordinates, "_force" otherwise */
        snprintf(labels[i], len + 8, "%s%s", c->name,
                 c->motion == TLBF_MOTION_ROTATIONAL ? "_moment" : "_force");
    }
    rc = tlbf_table_init(out, "Inverse Dynamics Generalized Forces", n,
                         (const char *const *)labels, 0, err);
    if (rc) goto done;
    rc = tlbf_state_create(sys, &st, err);
    if (rc) goto done;
    for (int k = 0; k < kin.n_times; ++k) {
        const size_t at = (size_t)k * (size_t)n;
        if ((rc = tlbf_state_set_time(sys, st, kin.time[k], err)) ||
            (rc = tlbf_state_set_q(sys, st, kin.q + at, err)) ||
            (rc = tlbf_state_set_u(sys, st, kin.qd + at, err)) ||
            (rc = tlbf_inverse_dynamics(sys, st, kin.qdd + at, tau, err))) {
            tlbf_error_prefix(err, "%s: time %.10g: ", mname, kin.time[k]);
            goto done;
        }
        if (!tlbf_all_finite(tau, (size_t)n)) {
            rc = tlbf_error_set(err, TLBF_ENUMERIC,
                                "%s: time %.10g: inverse dynamics gave a non-finite force", mname,
                                kin.time[k]);
            goto done;
        }
        rc = tlbf_table_append(out, kin.time[k], tau, err);
        if (rc) goto done;
    }
    goto done;

nomem:
    rc = tlbf_error_set(err, TLBF_ENOMEM, "inverse dynamics: out of memory");
done:
    if (st) tlbf_state_free(st);
    tlbf_kinematics_free(&kin);
    if (labels)
        for (int i = 0; i < n; ++i) free(labels[i]);
    free(labels);
    free(cols);
    free(rot);
    free(used);
    free(tau);
    if (rc) tlbf_table_free(out);
    return rc;
}
