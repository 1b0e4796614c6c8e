/* invdyn.c - inverse dynamics over a motion, OpenSim's pipeline (see
 * tlbf_dynamics.h for the steps and docs/validation.md for the comparison
 * with OpenSim's own results). */
#include "tlbf_dynamics.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
    for (int i = 0, j = pad; i < pad; ++i, --j)
        out[i] = 2.0 * x[0] - x[j];
    memcpy(out + pad, x, (size_t)n * sizeof *x);
    for (int i = pad + n, j = n - 2; i < 2 * pad + n; ++i, --j)
        out[i] = 2.0 * x[n - 1] - x[j];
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
    for (int i = 0; i < 3; ++i)
        y[i] = x[i];
    for (int i = 3; i < n; ++i)
        y[i] = a0 * x[i] + a1 * x[i - 1] + a1 * x[i - 2] + a0 * x[i - 3] - b1 * y[i - 1] -
            b2 * y[i - 2] - b3 * y[i - 3];
    /* backward pass: the same recursion over the reversed forward output */
    for (int i = 0; i < n; ++i)
        r[i] = y[n - 1 - i];
    for (int i = 0; i < 3; ++i)
        f2[i] = r[i];
    for (int i = 3; i < n; ++i)
        f2[i] = a0 * r[i] + a1 * r[i - 1] + a1 * r[i - 2] + a0 * r[i - 3] - b1 * f2[i - 1] -
            b2 * f2[i - 2] - b3 * f2[i - 3];
    for (int i = 0; i < n; ++i)
        y[i] = f2[n - 1 - i];
    free(r);
    return TLBF_OK;
}

/* ------------------------------------------------ natural quintic spline */

enum { QK = 6 }; /* B-spline order (degree 5) */

/* Knot vector of the natural quintic spline on breakpoints x[0..n): x[0]
 * and x[n-1] repeated QK times, the interior breakpoints once (n + 10 knots,
 * n + 4 B-splines); the same vector gsl_bspline_knots builds. */
static void spline_knots(int n, const double *x, double *t)
{
    for (int i = 0; i < QK; ++i) {
        t[i] = x[0];
        t[n + 4 + i] = x[n - 1];
    }
    for (int i = 1; i < n - 1; ++i)
        t[QK - 1 + i] = x[i];
}

/* The QK B-splines that are non-zero on breakpoint interval j (x[j] <= u <=
 * x[j+1]; B-splines j..j+5) and their derivatives up to order nd at u:
 * ders[d][r] is the d-th derivative of B-spline j+r. The Cox-de Boor
 * recurrence with derivatives (Piegl & Tiller, The NURBS Book, A2.3).
 * Written by hand because GSL 2.7's gsl_bspline_deriv_eval_nonzero finds the
 * interval by a linear scan over all knots, which made every fit O(n^2);
 * here the caller knows the interval, so a fit is O(n). */
static void bspline_derivs(const double *t, int j, double u, int nd, double ders[QK][QK])
{
    enum { P = QK - 1 };
    const int span = j + P; /* t[span] <= u <= t[span + 1] */
    double ndu[QK][QK], left[QK], right[QK], a[2][QK];
    ndu[0][0] = 1.0;
    for (int k = 1; k <= P; ++k) {
        left[k] = u - t[span + 1 - k];
        right[k] = t[span + k] - u;
        double saved = 0.0;
        for (int r = 0; r < k; ++r) {
            ndu[k][r] = right[r + 1] + left[k - r]; /* knot differences */
            const double temp = ndu[r][k - 1] / ndu[k][r];
            ndu[r][k] = saved + right[r + 1] * temp; /* basis of order k + 1 */
            saved = left[k - r] * temp;
        }
        ndu[k][k] = saved;
    }
    for (int r = 0; r <= P; ++r)
        ders[0][r] = ndu[r][P];
    for (int r = 0; r <= P; ++r) {
        int s1 = 0, s2 = 1;
        a[0][0] = 1.0;
        for (int k = 1; k <= nd; ++k) {
            double d = 0.0;
            const int rk = r - k, pk = P - k;
            if (r >= k) {
                a[s2][0] = a[s1][0] / ndu[pk + 1][rk];
                d = a[s2][0] * ndu[rk][pk];
            }
            const int j1 = rk >= -1 ? 1 : -rk;
            const int j2 = r - 1 <= pk ? k - 1 : P - r;
            for (int q = j1; q <= j2; ++q) {
                a[s2][q] = (a[s1][q] - a[s1][q - 1]) / ndu[pk + 1][rk + q];
                d += a[s2][q] * ndu[rk + q][pk];
            }
            if (r <= pk) {
                a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
                d += a[s2][k] * ndu[r][pk];
            }
            ders[k][r] = d;
            s1 = 1 - s1;
            s2 = 1 - s2;
        }
    }
    double f = P;
    for (int k = 1; k <= nd; ++k) {
        for (int r = 0; r <= P; ++r)
            ders[k][r] *= f;
        f *= P - k;
    }
}

static int check_spline_points(int n, const double *x, const double *y, tlbf_error *err)
{
    if (n < QK)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "quintic spline: %d points (at least %d are needed)", n, QK);
    for (int i = 0; i < n; ++i) {
        if (!isfinite(x[i]) || !isfinite(y[i]))
            return tlbf_error_set(err, TLBF_ENUMERIC, "quintic spline: point %d is not finite", i);
        if (i > 0 && !(x[i] > x[i - 1]))
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "quintic spline: knots not increasing at %d (%.17g after %.17g)",
                                  i, x[i], x[i - 1]);
    }
    return TLBF_OK;
}

int tlbf_quintic_spline_fit(tlbf_quintic_spline *s, int n, const double *x, const double *y,
                            tlbf_error *err)
{
    memset(s, 0, sizeof *s);
    int rc = check_spline_points(n, x, y, err);
    if (rc) return rc;
    const int N = n + 4; /* number of B-spline coefficients */
    const int kl = 5, ku = 5, ldab = 2 * kl + ku + 1;
    double *t = malloc((size_t)(n + 10) * sizeof *t);
    double *ab = calloc((size_t)ldab * (size_t)N, sizeof *ab);
    double *rhs = calloc((size_t)N, sizeof *rhs);
    lapack_int *ipiv = malloc((size_t)N * sizeof *ipiv);
    s->x = malloc((size_t)n * sizeof *s->x);
    s->c = malloc((size_t)(n - 1) * QK * sizeof *s->c);
    if (!t || !ab || !rhs || !ipiv || !s->x || !s->c) {
        rc = tlbf_error_set(err, TLBF_ENOMEM, "quintic spline: out of memory (%d points)", n);
        goto done;
    }
    spline_knots(n, x, t);
    double B[QK][QK];

    /* Collocation rows: f'''(x0) = f''''(x0) = 0, f(x_i) = y_i, then
     * f'''(x_n-1) = f''''(x_n-1) = 0. Row r touches B-splines j..j+5 of its
     * interval j, all within [r-5, r+5]. */
#define AB(i, j) ab[(size_t)(kl + ku + (i) - (j)) + (size_t)(j) * (size_t)ldab]
    for (int r = 0; r < N; ++r) {
        int order, at; /* derivative order, breakpoint index */
        if (r < 2) {
            at = 0;
            order = 3 + r;
        } else if (r < n + 2) {
            at = r - 2;
            order = 0;
        } else {
            at = n - 1;
            order = 3 + (r - n - 2);
        }
        const int j = at < n - 1 ? at : n - 2; /* interval holding x[at] */
        bspline_derivs(t, j, x[at], order, B);
        s->work++;
        for (int q = 0; q < QK; ++q)
            AB(r, j + q) = B[order][q];
        rhs[r] = order == 0 ? y[at] : 0.0;
    }
#undef AB
    lapack_int info = LAPACKE_dgbsv(LAPACK_COL_MAJOR, N, kl, ku, 1, ab, ldab, ipiv, rhs, N);
    if (info != 0) {
        rc = tlbf_error_set(err, TLBF_ENUMERIC,
                            "quintic spline: collocation system singular "
                            "(LAPACKE_dgbsv info %d)",
                            (int)info);
        goto done;
    }

    /* Taylor coefficients about each interval's midpoint, from the B-spline
     * form (evaluated inside the interval, so each piece is unambiguous). */
    for (int j = 0; j < n - 1; ++j) {
        bspline_derivs(t, j, 0.5 * (x[j] + x[j + 1]), QK - 1, B);
        s->work++;
        double fact = 1.0;
        for (int p = 0; p < QK; ++p) {
            double v = 0.0;
            for (int q = 0; q < QK; ++q)
                v += rhs[j + q] * B[p][q];
            if (p > 0) fact *= p;
            s->c[(size_t)j * QK + (size_t)p] = v / fact;
        }
    }
    memcpy(s->x, x, (size_t)n * sizeof *x);
    s->n = n;

done:
    free(t);
    free(ab);
    free(rhs);
    free(ipiv);
    if (rc) tlbf_quintic_spline_free(s);
    return rc;
}

/* Piece j of s (x[j] <= t < x[j+1], or an end piece beyond the knots):
 * d^deriv/dt^deriv of sum_p c_p (t - m_j)^p by Horner. */
static double spline_piece_eval(const tlbf_quintic_spline *s, int j, double t, int deriv)
{
    if (deriv >= QK) return 0.0;
    const double *c = s->c + (size_t)j * QK;
    double d = t - 0.5 * (s->x[j] + s->x[j + 1]);
    double v = 0.0;
    for (int p = QK - 1; p >= deriv; --p) {
        double f = 1.0;
        for (int k = 0; k < deriv; ++k)
            f *= (double)(p - k);
        v = v * d + f * c[p];
    }
    return v;
}

double tlbf_quintic_spline_eval(const tlbf_quintic_spline *s, double t, int deriv)
{
    if (s->n < 2 || deriv < 0) return NAN;
    /* interval j with x[j] <= t < x[j+1], clamped to the end pieces */
    int lo = 0, hi = s->n - 1;
    if (t <= s->x[0])
        hi = 1;
    else if (t >= s->x[s->n - 1])
        lo = s->n - 2;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (t < s->x[mid])
            hi = mid;
        else
            lo = mid;
    }
    return spline_piece_eval(s, lo, t, deriv);
}

/* The same at increasing t: *piece carries the interval from the previous
 * call, so a sweep over sorted points costs O(points + knots), not a search
 * per point. */
static double spline_sweep_eval(tlbf_quintic_spline *s, int *piece, double t, int deriv)
{
    while (*piece < s->n - 2 && t >= s->x[*piece + 1]) {
        ++*piece;
        s->work++;
    }
    return spline_piece_eval(s, *piece, t, deriv);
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
    while (i < n && !(t < grid[i]))
        ++i;
    return i > 0 ? i - 1 : 0;
}

/* The processed signal: n columns on a common time grid. */
typedef struct signal_set {
    int ng;       /* grid size */
    double *grid; /* ng times */
    double *sig;  /* n columns x ng, column-major (signal i at sig + i*ng) */
    double dt;    /* sample interval of a uniform grid (filtered case) */
    long work;    /* spline work of the resampling (see tlbf_kinematics.work) */
} signal_set;

static void signal_set_free(signal_set *s)
{
    free(s->grid);
    free(s->sig);
    memset(s, 0, sizeof *s);
}

static const char *motion_label(const tlbf_table *motion, const tlbf_invdyn_options *opt)
{
    if (opt && opt->source) return opt->source;
    return motion->name && motion->name[0] ? motion->name : "motion";
}

/* The selected columns as they are, on the motion's own times. */
static int copy_columns(const tlbf_table *motion, int n, const int *columns, signal_set *s)
{
    const int nr = motion->n_rows;
    s->ng = nr;
    s->grid = malloc((size_t)nr * sizeof *s->grid);
    s->sig = malloc((size_t)nr * (size_t)(n ? n : 1) * sizeof *s->sig);
    if (!s->grid || !s->sig) return TLBF_ENOMEM;
    memcpy(s->grid, motion->time, (size_t)nr * sizeof *s->grid);
    for (int i = 0; i < n; ++i)
        for (int r = 0; r < nr; ++r)
            s->sig[(size_t)i * nr + r] = motion->data[(size_t)r * motion->n_cols + columns[i]];
    return TLBF_OK;
}

/* Storage::pad(size/2): time and every selected column reflected and
 * negated about the ends. */
static int pad_columns(const tlbf_table *motion, int n, const int *columns, signal_set *s)
{
    const int nr = motion->n_rows, pad = nr / 2, np = nr + 2 * pad;
    double *col = malloc((size_t)nr * sizeof *col);
    s->ng = np;
    s->grid = malloc((size_t)np * sizeof *s->grid);
    s->sig = malloc((size_t)np * (size_t)(n ? n : 1) * sizeof *s->sig);
    if (!col || !s->grid || !s->sig) {
        free(col);
        return TLBF_ENOMEM;
    }
    tlbf_signal_pad(nr, motion->time, pad, s->grid, NULL);
    for (int i = 0; i < n; ++i) {
        for (int r = 0; r < nr; ++r)
            col[r] = motion->data[(size_t)r * motion->n_cols + columns[i]];
        tlbf_signal_pad(nr, col, pad, s->sig + (size_t)i * np, NULL);
    }
    free(col);
    return TLBF_OK;
}

/* Storage::lowpassIIR's resampling: when the steps are not uniform (the
 * printed times of a .mot never are exactly), every column is splined and
 * sampled on the smallest step (at most TLBF_MAX_RESAMPLE_SIZE samples).
 * Sets s->dt either way. */
static int resample_uniform(int n, signal_set *s, tlbf_error *err)
{
    const double *pt = s->grid;
    const int np = s->ng;
    double dtmin = INFINITY;
    for (int r = 1; r < np; ++r)
        if (pt[r] - pt[r - 1] < dtmin) dtmin = pt[r] - pt[r - 1];
    const double avg = (pt[np - 1] - pt[0]) / (np - 1);
    if (!(dtmin > DBL_EPSILON))
        return tlbf_error_set(err, TLBF_EINVAL, "time steps too small to resample (%g s)", dtmin);
    s->dt = dtmin;
    if (!(avg - dtmin > DBL_EPSILON)) return TLBF_OK;
    const double range = pt[np - 1] - pt[0];
    if (range / dtmin > TLBF_MAX_RESAMPLE_SIZE) dtmin = range / TLBF_MAX_RESAMPLE_SIZE;
    s->dt = dtmin;
    /* GCVSplineSet::constructStorage: x = first; x <= last; x += dt */
    const int cap = 10 + (int)(range / dtmin);
    signal_set r = {0};
    r.dt = dtmin;
    r.grid = malloc((size_t)cap * sizeof *r.grid);
    if (!r.grid) return TLBF_ENOMEM;
    for (double t = pt[0]; t <= pt[np - 1] && r.ng < cap; t += dtmin)
        r.grid[r.ng++] = t;
    r.sig = malloc((size_t)r.ng * (size_t)(n ? n : 1) * sizeof *r.sig);
    if (!r.sig) {
        signal_set_free(&r);
        return TLBF_ENOMEM;
    }
    for (int i = 0; i < n; ++i) {
        tlbf_quintic_spline sp;
        int rc = tlbf_quintic_spline_fit(&sp, np, pt, s->sig + (size_t)i * np, err);
        if (rc) {
            signal_set_free(&r);
            return rc;
        }
        int piece = 0;
        for (int k = 0; k < r.ng; ++k)
            r.sig[(size_t)i * r.ng + k] = spline_sweep_eval(&sp, &piece, r.grid[k], 0);
        r.work += sp.work;
        tlbf_quintic_spline_free(&sp);
    }
    r.work += s->work;
    signal_set_free(s);
    *s = r;
    return TLBF_OK;
}

/* Highest usable cut-off, as a fraction of the Nyquist frequency. At and
 * above Nyquist the filter is no low-pass at all (OpenSim silently lowers
 * such a cut-off to 0.49 fs); just below it, the recursion's start-up
 * transient rings at the sampling rate, decaying ever more slowly, and the
 * second derivative turns it into forces many times too large: arm26 at
 * 120 Hz gives 2.7 N m up to 55 Hz, 5 N m at 56 Hz, 190 N m at 58 Hz and
 * 2,978 N m at 59 Hz (docs/validation.md). */
#define TLBF_LOWPASS_MAX_NYQUIST_FRACTION 0.9

static int check_cutoff(double fc, double dt, tlbf_error *err)
{
    const double fs = 1.0 / dt, nyquist = 0.5 * fs;
    const double limit = TLBF_LOWPASS_MAX_NYQUIST_FRACTION * nyquist;
    if (!(fc > 0) || !isfinite(fc))
        return tlbf_error_set(err, TLBF_EINVAL,
                              "low-pass cut-off %g Hz: it must be a positive frequency", fc);
    if (fc >= limit)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "low-pass cut-off %g Hz is %s the Nyquist frequency %.6g Hz of the "
                              "motion (sampled at %.6g Hz, every %.6g s, after resampling): it "
                              "must be below %.6g Hz (%g of Nyquist)",
                              fc, fc >= nyquist * (1 - 1e-6) ? "at or above" : "too close to",
                              nyquist, fs, dt, limit, TLBF_LOWPASS_MAX_NYQUIST_FRACTION);
    return TLBF_OK;
}

/* Pad, resample, low-pass: the processed signal, and the window k0..k1 of
 * its samples inside the motion's time range. */
static int filter_columns(const tlbf_table *motion, int n, const int *columns,
                          const tlbf_invdyn_options *opt, signal_set *s, int *k0, int *k1,
                          tlbf_error *err)
{
    int rc = pad_columns(motion, n, columns, s);
    if (rc == TLBF_OK) rc = resample_uniform(n, s, err);
    if (rc == TLBF_OK) rc = check_cutoff(opt->lowpass_hz, s->dt, err);
    if (rc) return rc;
    double *tmp = malloc((size_t)s->ng * sizeof *tmp);
    if (!tmp) return TLBF_ENOMEM;
    for (int i = 0; i < n && !rc; ++i) {
        double *x = s->sig + (size_t)i * s->ng;
        rc = tlbf_signal_lowpass_iir(s->dt, opt->lowpass_hz, s->ng, x, tmp, err);
        if (!rc) memcpy(x, tmp, (size_t)s->ng * sizeof *tmp);
    }
    free(tmp);
    /* InverseDynamicsTool: the samples of the processed storage inside
     * the motion's time range, from the last one at or before its start. */
    *k0 = find_index(s->grid, s->ng, motion->time[0]);
    *k1 = find_index(s->grid, s->ng, motion->time[motion->n_rows - 1]);
    return rc;
}

/* Spline every signal and take q, qd, qdd at the grid points k0..k1 (the
 * spline's own knots, so no interval search). */
static int differentiate(const signal_set *s, int n, int k0, int k1, tlbf_kinematics *kin,
                         tlbf_error *err)
{
    kin->n_times = k1 - k0 + 1;
    kin->n_coords = n;
    kin->work = s->work;
    size_t nn = (size_t)kin->n_times * (size_t)(n ? n : 1);
    kin->time = malloc((size_t)kin->n_times * sizeof *kin->time);
    kin->q = malloc(nn * sizeof *kin->q);
    kin->qd = malloc(nn * sizeof *kin->qd);
    kin->qdd = malloc(nn * sizeof *kin->qdd);
    if (!kin->time || !kin->q || !kin->qd || !kin->qdd) return TLBF_ENOMEM;
    memcpy(kin->time, s->grid + k0, (size_t)kin->n_times * sizeof *kin->time);
    for (int i = 0; i < n; ++i) {
        tlbf_quintic_spline sp;
        int rc = tlbf_quintic_spline_fit(&sp, s->ng, s->grid, s->sig + (size_t)i * s->ng, err);
        if (rc) return rc;
        for (int k = k0; k <= k1; ++k) {
            const int piece = k < s->ng - 1 ? k : s->ng - 2;
            const size_t at = (size_t)(k - k0) * (size_t)n + (size_t)i;
            kin->q[at] = spline_piece_eval(&sp, piece, s->grid[k], 0);
            kin->qd[at] = spline_piece_eval(&sp, piece, s->grid[k], 1);
            kin->qdd[at] = spline_piece_eval(&sp, piece, s->grid[k], 2);
        }
        kin->work += sp.work;
        tlbf_quintic_spline_free(&sp);
    }
    return TLBF_OK;
}

int tlbf_invdyn_kinematics(const tlbf_table *motion, int n, const int *columns,
                           const int *rotational, const tlbf_invdyn_options *opt,
                           tlbf_kinematics *kin, tlbf_error *err)
{
    memset(kin, 0, sizeof *kin);
    const int nr = motion->n_rows;
    const int filter = opt && isfinite(opt->lowpass_hz) && opt->lowpass_hz > 0;
    const char *mname = motion_label(motion, opt);
    if (nr < QK)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: %d rows; differentiating a motion needs at least %d", mname, nr,
                              QK);
    for (int i = 0; i < n; ++i)
        if (columns[i] < 0 || columns[i] >= motion->n_cols)
            return tlbf_error_set(err, TLBF_EINVAL, "%s: column index %d out of range", mname,
                                  columns[i]);

    signal_set s = {0};
    int k0 = 0, k1 = nr - 1; /* output = grid[k0..k1] */
    int rc = filter ? filter_columns(motion, n, columns, opt, &s, &k0, &k1, err)
                    : copy_columns(motion, n, columns, &s);
    if (rc == TLBF_OK) {
        /* degrees to radians (after filtering, as OpenSim; the filter is linear) */
        if (motion->in_degrees)
            for (int i = 0; i < n; ++i)
                if (rotational[i])
                    for (int k = 0; k < s.ng; ++k)
                        s.sig[(size_t)i * s.ng + k] *= PI / 180.0;
        rc = differentiate(&s, n, k0, k1, kin, err);
    }
    if (rc == TLBF_ENOMEM)
        tlbf_error_set(err, TLBF_ENOMEM, "%s: inverse dynamics: out of memory (%d rows)", mname,
                       nr);
    else if (rc)
        tlbf_error_prefix(err, "%s: ", mname);
    signal_set_free(&s);
    if (rc) tlbf_kinematics_free(kin);
    return rc;
}

/* --------------------------------------------------- inverse dynamics */

/* A coordinate column's value beyond this (degrees, radians or metres) is
 * not a pose but a damaged file: 1e6 degrees is 2,800 turns, 1e6 m a
 * thousand kilometres. Caught here, because a finite but absurd value (1e308)
 * otherwise overflows in the spline and surfaces as a non-finite force
 * somewhere else entirely. */
#define TLBF_INVDYN_MAX_COORDINATE 1e6

/* Append s to a growing message buffer (truncating politely). */
static void cat_name(char *buf, size_t size, const char *s)
{
    size_t len = strlen(buf);
    if (len + 8 >= size) return;
    snprintf(buf + len, size - len, "%s'%s'", len ? ", " : "", s);
}

/* "<source>:<line>" of motion row r when the table came from a file,
 * else "<source>: time <t>". */
static void row_place(const tlbf_table *m, const char *mname, int r, char *buf, size_t size)
{
    if (m->line && m->line[r] > 0)
        snprintf(buf, size, "%s:%d", mname, m->line[r]);
    else
        snprintf(buf, size, "%s: time %.10g", mname, m->time[r]);
}

/* Every value of column c must be a plausible coordinate. */
static int check_column_values(const tlbf_table *m, const char *mname, int c, tlbf_error *err)
{
    for (int r = 0; r < m->n_rows; ++r) {
        const double v = m->data[(size_t)r * m->n_cols + c];
        if (isfinite(v) && fabs(v) <= TLBF_INVDYN_MAX_COORDINATE) continue;
        char place[600];
        row_place(m, mname, r, place, sizeof place);
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: column '%s': value %.10g (time %.10g) is not a plausible "
                              "coordinate (|value| > %g %s)",
                              place, m->labels[c], v, m->time[r], TLBF_INVDYN_MAX_COORDINATE,
                              m->in_degrees ? "degrees or metres" : "radians or metres");
    }
    return TLBF_OK;
}

/* Match the system's unlocked coordinates to columns (cols, rot), marking
 * used ones; every missing one is named. */
static int match_coordinates(const tlbf_system *sys, const tlbf_table *motion, const char *mname,
                             int *cols, int *rot, int *used, tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    const int n = tlbf_system_n(sys);
    char list[700] = "";
    int n_missing = 0;
    for (int i = 0; i < n; ++i) {
        const tlbf_coordinate_desc *c = &d->coords[tlbf_system_coordinate_desc(sys, i)];
        cols[i] = tlbf_table_find_coordinate(motion, c->name);
        rot[i] = c->motion != TLBF_MOTION_TRANSLATIONAL;
        if (cols[i] < 0) {
            cat_name(list, sizeof list, c->name);
            n_missing++;
        } else {
            used[cols[i]] = 1;
        }
    }
    if (n_missing)
        return tlbf_error_set(err, TLBF_EINVAL,
                              "%s: the motion lacks %d of the model's %d unlocked coordinates: %s",
                              mname, n_missing, n, list);
    for (int i = 0; i < n; ++i) {
        int rc = check_column_values(motion, mname, cols[i], err);
        if (rc) return rc;
    }
    return TLBF_OK;
}

/* Columns of locked coordinates must hold the locked value (then they are
 * ignored with a note); the other unused columns get one note. */
static int check_other_columns(const tlbf_model_desc *d, const tlbf_table *motion,
                               const char *mname, int *used, tlbf_notes *notes, tlbf_error *err)
{
    for (int j = 0; j < d->n_coords; ++j) {
        const tlbf_coordinate_desc *c = &d->coords[j];
        if (!c->locked) continue;
        int cc = tlbf_table_find_coordinate(motion, c->name);
        if (cc < 0) continue;
        used[cc] = 1;
        double scale =
            (motion->in_degrees && c->motion != TLBF_MOTION_TRANSLATIONAL) ? PI / 180.0 : 1.0;
        for (int r = 0; r < motion->n_rows; ++r) {
            double v = motion->data[(size_t)r * motion->n_cols + cc] * scale;
            /* 1e-6: the motion's printed precision (8 digits in degrees) */
            if (fabs(v - c->default_value) <= 1e-6 * (1.0 + fabs(c->default_value))) continue;
            char place[600];
            row_place(motion, mname, r, place, sizeof place);
            return tlbf_error_set(err, TLBF_EINVAL,
                                  "%s: coordinate '%s' is locked at %.10g in the model, but "
                                  "the motion moves it (time %.10g: %.10g%s); unlock it or "
                                  "drop the column",
                                  place, c->name, c->default_value, motion->time[r],
                                  motion->data[(size_t)r * motion->n_cols + cc],
                                  scale != 1.0 ? " deg" : "");
        }
        if (tlbf_notes_add(notes,
                           "%s: column '%s' holds a locked coordinate at its locked "
                           "value: ignored",
                           mname, c->name))
            return tlbf_error_set(err, TLBF_ENOMEM, "inverse dynamics: out of memory");
    }
    char list[700] = "";
    int n_extra = 0;
    for (int c = 0; c < motion->n_cols; ++c)
        if (!used[c]) {
            cat_name(list, sizeof list, motion->labels[c]);
            n_extra++;
        }
    if (n_extra &&
        tlbf_notes_add(notes, "%s: %d column%s ignored: %s", mname, n_extra,
                       n_extra > 1 ? "s are not model coordinates," : " is not a model coordinate,",
                       list))
        return tlbf_error_set(err, TLBF_ENOMEM, "inverse dynamics: out of memory");
    return TLBF_OK;
}

/* out (initialized here): tau at every kinematics sample. */
static int forces(const tlbf_system *sys, const tlbf_kinematics *kin, const char *mname,
                  tlbf_table *out, tlbf_error *err)
{
    const tlbf_model_desc *d = tlbf_system_desc(sys);
    const int n = tlbf_system_n(sys);
    char **labels = calloc((size_t)(n ? n : 1), sizeof *labels);
    double *tau = malloc((size_t)(n ? n : 1) * sizeof *tau);
    tlbf_state *st = NULL;
    int rc = labels && tau ? TLBF_OK : TLBF_ENOMEM;
    for (int i = 0; i < n && !rc; ++i) {
        const tlbf_coordinate_desc *c = &d->coords[tlbf_system_coordinate_desc(sys, i)];
        size_t len = strlen(c->name);
        labels[i] = malloc(len + 8);
        if (!labels[i]) rc = TLBF_ENOMEM;
        /* OpenSim: "_moment" for Rotational coordinates, "_force" otherwise */
        else
            snprintf(labels[i], len + 8, "%s%s", c->name,
                     c->motion == TLBF_MOTION_ROTATIONAL ? "_moment" : "_force");
    }
    if (rc) tlbf_error_set(err, TLBF_ENOMEM, "inverse dynamics: out of memory");
    if (!rc)
        rc = tlbf_table_init(out, "Inverse Dynamics Generalized Forces", n,
                             (const char *const *)labels, 0, err);
    if (!rc) rc = tlbf_state_create(sys, &st, err);
    for (int k = 0; k < kin->n_times && !rc; ++k) {
        const size_t at = (size_t)k * (size_t)n;
        if ((rc = tlbf_state_set_time(sys, st, kin->time[k], err)) ||
            (rc = tlbf_state_set_q(sys, st, kin->q + at, err)) ||
            (rc = tlbf_state_set_u(sys, st, kin->qd + at, err)) ||
            (rc = tlbf_inverse_dynamics(sys, st, kin->qdd + at, tau, err))) {
            tlbf_error_prefix(err, "%s: time %.10g: ", mname, kin->time[k]);
            break;
        }
        if (!tlbf_all_finite(tau, (size_t)n)) {
            rc = tlbf_error_set(err, TLBF_ENUMERIC,
                                "%s: time %.10g: inverse dynamics gave a non-finite force", mname,
                                kin->time[k]);
            break;
        }
        rc = tlbf_table_append(out, kin->time[k], tau, err);
    }
    if (st) tlbf_state_free(st);
    if (labels)
        for (int i = 0; i < n; ++i)
            free(labels[i]);
    free(labels);
    free(tau);
    return rc;
}

int tlbf_invdyn_run(const tlbf_system *sys, const tlbf_table *motion,
                    const tlbf_invdyn_options *opt, tlbf_table *out, tlbf_notes *notes,
                    tlbf_error *err)
{
    memset(out, 0, sizeof *out);
    const int n = tlbf_system_n(sys);
    const char *mname = motion_label(motion, opt);
    int *cols = calloc((size_t)(n ? n : 1), sizeof *cols);
    int *rot = calloc((size_t)(n ? n : 1), sizeof *rot);
    int *used = calloc((size_t)(motion->n_cols ? motion->n_cols : 1), sizeof *used);
    tlbf_kinematics kin = {0};
    int rc = cols && rot && used
        ? TLBF_OK
        : tlbf_error_set(err, TLBF_ENOMEM, "inverse dynamics: out of memory");
    if (!rc) rc = match_coordinates(sys, motion, mname, cols, rot, used, err);
    if (!rc) rc = check_other_columns(tlbf_system_desc(sys), motion, mname, used, notes, err);
    if (!rc) rc = tlbf_invdyn_kinematics(motion, n, cols, rot, opt, &kin, err);
    if (!rc) rc = forces(sys, &kin, mname, out, err);
    tlbf_kinematics_free(&kin);
    free(cols);
    free(rot);
    free(used);
    if (rc) tlbf_table_free(out);
    return rc;
}
