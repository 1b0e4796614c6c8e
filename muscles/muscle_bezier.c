/* muscle_bezier.c - Millard 2012's curves: segmented quintic Bezier curves
 * built from their parameters as OpenSim's SmoothSegmentedFunctionFactory
 * and SegmentedQuinticBezierToolkit do (re-derived, not copied;
 * docs/muscles.md). Written by hand because no packaged C library builds
 * these curves. Evaluation solves x(u) = x by bracketed Newton on the
 * monotone segment and returns y(u) and dy/dx = y'(u) / x'(u). */
#include "muscle_internal.h"

#include <math.h>

/* OpenSim's map from the user's curviness in [0, 1] to the control-point
 * fraction. */
static double scale_curviness(double c)
{
    return 0.1 + 0.8 * c;
}

/* Quintic Bernstein polynomial and its u-derivative. */
static double bernstein5(const double p[6], double u, double *dpdu)
{
    double t = 1.0 - u;
    double u2 = u * u, t2 = t * t;
    double b[6] = {t2 * t2 * t,      5 * u * t2 * t2, 10 * u2 * t2 * t,
                   10 * u2 * u * t2, 5 * u2 * u2 * t, u2 * u2 * u};
    double d[5] = {t2 * t2, 4 * u * t2 * t, 6 * u2 * t2, 4 * u2 * u * t, u2 * u2};
    double v = 0.0, dv = 0.0;
    for (int k = 0; k < 6; k++)
        v += b[k] * p[k];
    for (int k = 0; k < 5; k++)
        dv += d[k] * (p[k + 1] - p[k]);
    *dpdu = 5.0 * dv;
    return v;
}

/* Control points of one C-shaped corner between (x0, y0) with slope dydx0
 * and (x1, y1) with slope dydx1: the middle points sit at the fraction
 * `curviness` of the way from each end to the tangents' intersection. */
void muscle_bezier_corner(muscle_bezier *b, int seg, double x0, double y0, double dydx0, double x1,
                          double y1, double dydx1, double curviness)
{
    double xc;
    if (fabs(dydx0 - dydx1) > 1.4901161193847656e-08)
        xc = (y1 - y0 - x1 * dydx1 + x0 * dydx0) / (dydx0 - dydx1);
    else
        xc = 0.5 * (x0 + x1);
    double yc = (xc - x1) * dydx1 + y1;
    double x0m = x0 + curviness * (xc - x0), y0m = y0 + curviness * (yc - y0);
    double x1m = x1 + curviness * (xc - x1), y1m = y1 + curviness * (yc - y1);
    double px[6] = {x0, x0m, x0m, x1m, x1m, x1};
    double py[6] = {y0, y0m, y0m, y1m, y1m, y1};
    for (int k = 0; k < 6; k++) {
        b->px[seg][k] = px[k];
        b->py[seg][k] = py[k];
    }
}

static void set_ends(muscle_bezier *b, int n_seg, double x0, double x1, double y0, double y1,
                     double dydx0, double dydx1)
{
    b->n_seg = n_seg;
    b->x0 = x0;
    b->x1 = x1;
    b->y0 = y0;
    b->y1 = y1;
    b->dydx0 = dydx0;
    b->dydx1 = dydx1;
}

double muscle_bezier_value(const muscle_bezier *b, double x, double *dydx)
{
    if (x <= b->x0) {
        *dydx = b->dydx0;
        return b->y0 + b->dydx0 * (x - b->x0);
    }
    if (x >= b->x1) {
        *dydx = b->dydx1;
        return b->y1 + b->dydx1 * (x - b->x1);
    }
    int s = 0;
    while (s < b->n_seg - 1 && x > b->px[s][5])
        s++;
    const double *px = b->px[s], *py = b->py[s];
    double lo = 0.0, hi = 1.0;
    double u = (x - px[0]) / (px[5] - px[0]);
    double dxdu = 0.0;
    for (int it = 0; it < 100; it++) {
        double xu = bernstein5(px, u, &dxdu) - x;
        if (xu > 0.0)
            hi = u;
        else
            lo = u;
        if (fabs(xu) <= 1e-15 * (1.0 + fabs(x))) break;
        double next = (dxdu > 0.0) ? u - xu / dxdu : -1.0;
        u = (next > lo && next < hi) ? next : 0.5 * (lo + hi);
        if (hi - lo < 1e-16) break;
    }
    double dydu;
    double y = bernstein5(py, u, &dydu);
    bernstein5(px, u, &dxdu);
    *dydx = dydu / dxdu;
    return y;
}

/* OpenSim's createFiberActiveForceLengthCurve with the optimum at 1 and
 * curviness 1 (ActiveForceLengthCurve): five corners. */
int muscle_millard_active_fl(muscle_bezier *b, double x0, double x1, double x3, double ylow,
                             double dydx)
{
    const double x2 = 1.0, c = scale_curviness(1.0);
    double xdelta = 0.0259 * x2; /* half the sarcomere's plateau width */
    double xs = x2 - xdelta;
    double y1 = 1.0 - dydx * (xs - x1);
    double dydx01 = y1 / (x1 - (x0 + xdelta));
    double x01 = x0 + xdelta + 0.5 * (x1 - (x0 + xdelta)), y01 = 0.5 * y1;
    double x1s = x1 + 0.5 * (xs - x1), y1s = y1 + 0.5 * (1.0 - y1);
    double x23 = (x2 + xdelta) + 0.5 * ((x3 - xdelta) - (x2 + xdelta)), y23 = 0.5;
    double dydx23 = -1.0 / ((x3 - xdelta) - (x2 + xdelta));
    muscle_bezier_corner(b, 0, x0, ylow, 0.0, x01, y01, dydx01, c);
    muscle_bezier_corner(b, 1, x01, y01, dydx01, x1s, y1s, dydx, c);
    muscle_bezier_corner(b, 2, x1s, y1s, dydx, x2, 1.0, 0.0, c);
    muscle_bezier_corner(b, 3, x2, 1.0, 0.0, x23, y23, dydx23, c);
    muscle_bezier_corner(b, 4, x23, y23, dydx23, x3, ylow, 0.0, c);
    set_ends(b, 5, x0, x3, ylow, ylow, 0.0, 0.0);
    return TLBF_OK;
}

/* OpenSim 4's createFiberForceLengthCurve: a low-stiffness foot and the
 * corner up to (1 + e1, 1) with slope kiso. */
int muscle_millard_fiber_fl(muscle_bezier *b, double e0, double e1, double klow, double kiso,
                            double curviness)
{
    double c = scale_curviness(curviness);
    double xzero = 1.0 + e0, xiso = 1.0 + e1;
    double dx = fmin(0.1 / kiso, 0.1 * (xiso - xzero));
    double xlow = xzero + dx, xfoot = xzero + 0.5 * dx;
    double ylow = klow * (xlow - xfoot);
    muscle_bezier_corner(b, 0, xzero, 0.0, 0.0, xlow, ylow, klow, c);
    muscle_bezier_corner(b, 1, xlow, ylow, klow, xiso, 1.0, kiso, c);
    set_ends(b, 2, xzero, xiso, 0.0, 1.0, 0.0, kiso);
    return TLBF_OK;
}

/* createTendonForceLengthCurve: a toe of two corners ending at force ftoe,
 * then the line of slope kiso through (1 + e0, 1). x is l_T / l_TS. */
int muscle_millard_tendon_fl(muscle_bezier *b, double e0, double kiso, double ftoe,
                             double curviness)
{
    double c = scale_curviness(curviness);
    double xiso = 1.0 + e0;
    double xtoe = (ftoe - 1.0) / kiso + xiso;
    double xfoot = 1.0 + (xtoe - 1.0) / 10.0;
    double ytoemid = 0.5 * ftoe;
    double xtoemid = (ytoemid - 1.0) / kiso + xiso;
    double dydx_toemid = ytoemid / (xtoemid - xfoot);
    double xctrl = xfoot + 0.5 * (xtoemid - xfoot);
    double yctrl = dydx_toemid * (xctrl - xfoot);
    muscle_bezier_corner(b, 0, 1.0, 0.0, 0.0, xctrl, yctrl, dydx_toemid, c);
    muscle_bezier_corner(b, 1, xctrl, yctrl, dydx_toemid, xtoe, ftoe, kiso, c);
    set_ends(b, 2, 1.0, xtoe, 0.0, ftoe, 0.0, kiso);
    return TLBF_OK;
}

/* OpenSim 4's createFiberForceVelocityCurve: four corners through
 * (-1, 0), (-0.9, .), (0, 1), (0.9, .), (1, fmax_e). */
int muscle_millard_force_velocity(muscle_bezier *b, double fmax_e, double dydx_c,
                                  double dydx_near_c, double dydx_iso, double dydx_e,
                                  double dydx_near_e, double conc_curviness, double ecc_curviness)
{
    double cc = scale_curviness(conc_curviness), ce = scale_curviness(ecc_curviness);
    double xnc = -0.9, ync = 0.5 * dydx_near_c * (xnc + 1.0) + 0.5 * dydx_c * (xnc + 1.0);
    double xne = 0.9;
    double yne = fmax_e + 0.5 * dydx_near_e * (xne - 1.0) + 0.5 * dydx_e * (xne - 1.0);
    muscle_bezier_corner(b, 0, -1.0, 0.0, dydx_c, xnc, ync, dydx_near_c, cc);
    muscle_bezier_corner(b, 1, xnc, ync, dydx_near_c, 0.0, 1.0, dydx_iso, cc);
    muscle_bezier_corner(b, 2, 0.0, 1.0, dydx_iso, xne, yne, dydx_near_e, ce);
    muscle_bezier_corner(b, 3, xne, yne, dydx_near_e, 1.0, fmax_e, dydx_e, ce);
    set_ends(b, 4, -1.0, 1.0, 0.0, fmax_e, dydx_c, dydx_e);
    return TLBF_OK;
}
