/* plot.c - line plots through PLplot (svg and pngcairo devices). */
#include "tlbf_io.h"

#include <math.h>
#include <plplot.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* tlbf's palette: index 0 of PLplot's cmap0 is the background (white),
 * 1 the axes (black), then ten line colours (colour-blind-safe order). */
static const int palette[12][3] = {
    {255, 255, 255}, {0, 0, 0},       {0, 0, 0},      {0, 114, 178}, {213, 94, 0},    {0, 158, 115},
    {230, 159, 0},   {204, 121, 167}, {86, 180, 233}, {120, 80, 40}, {200, 200, 200}, {170, 0, 255},
};

static int file_nonempty(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) return 0;
    int c = fgetc(f);
    fclose(f);
    return c != EOF;
}

static void limits(const tlbf_plot_panel *p, double *x0, double *x1, double *y0, double *y1)
{
    *x0 = *y0 = INFINITY;
    *x1 = *y1 = -INFINITY;
    for (int s = 0; s < p->n_series; ++s)
        for (int i = 0; i < p->series[s].n; ++i) {
            double x = p->series[s].x[i], y = p->series[s].y[i];
            if (!isfinite(x) || !isfinite(y)) continue;
            if (x < *x0) *x0 = x;
            if (x > *x1) *x1 = x;
            if (y < *y0) *y0 = y;
            if (y > *y1) *y1 = y;
        }
    if (!isfinite(*x0)) {
        *x0 = 0;
        *x1 = 1;
    }
    if (!isfinite(*y0)) {
        *y0 = 0;
        *y1 = 1;
    }
    if (*x1 - *x0 <= 0) {
        *x0 -= 0.5;
        *x1 += 0.5;
    }
    double dy = *y1 - *y0;
    if (dy <= 1e-12 * fmax(1.0, fabs(*y1))) {
        dy = fmax(1e-3, 0.1 * fabs(*y1));
        *y0 -= dy;
        *y1 += dy;
    } else {
        *y0 -= 0.06 * dy;
        *y1 += 0.06 * dy;
    }
}

static void draw(const char *title, int n_panels, const tlbf_plot_panel *panels)
{
    pladv(0);
    for (int pi = 0; pi < n_panels; ++pi) {
        const tlbf_plot_panel *p = &panels[pi];
        double h = 0.90 / n_panels, top = 0.94 - pi * h;
        plschr(0, 0.8);
        plvpor(0.15, 0.68, top - h + 0.075, top - 0.045); /* room for the y label */
        double x0, x1, y0, y1;
        limits(p, &x0, &x1, &y0, &y1);
        plwind(x0, x1, y0, y1);
        plcol0(10); /* light grey grid, then black axes */
        pllsty(1);
        plwidth(0.5);
        plbox("g", 0.0, 0, "g", 0.0, 0);
        plcol0(1);
        plwidth(1.0);
        plbox("bcnst", 0.0, 0, "bcnstv", 0.0, 0);
        pllab(p->xlabel ? p->xlabel : "", p->ylabel ? p->ylabel : "", p->title ? p->title : "");
        int nleg = 0;
        for (int s = 0; s < p->n_series; ++s) {
            const tlbf_plot_series *sr = &p->series[s];
            if (sr->n < 1) continue;
            plcol0(2 + (sr->color % 10 + 10) % 10);
            pllsty(sr->style >= 1 && sr->style <= 8 ? sr->style : 1);
            plwidth(1.6);
            plline(sr->n, sr->x, sr->y);
            if (sr->label) ++nleg;
        }
        pllsty(1);
        plwidth(1.0);
        if (nleg > 0) {
            PLINT *opt = calloc((size_t)nleg, sizeof(PLINT)),
                  *tcol = calloc((size_t)nleg, sizeof(PLINT));
            PLINT *lcol = calloc((size_t)nleg, sizeof(PLINT)),
                  *lsty = calloc((size_t)nleg, sizeof(PLINT));
            PLFLT *lw = calloc((size_t)nleg, sizeof(PLFLT));
            const char **text = calloc((size_t)nleg, sizeof(char *));
            if (opt && tcol && lcol && lsty && lw && text) {
                int j = 0;
                for (int s = 0; s < p->n_series; ++s) {
                    const tlbf_plot_series *sr = &p->series[s];
                    if (sr->n < 1 || !sr->label) continue;
                    opt[j] = PL_LEGEND_LINE;
                    tcol[j] = 1;
                    lcol[j] = 2 + (sr->color % 10 + 10) % 10;
                    lsty[j] = sr->style >= 1 && sr->style <= 8 ? sr->style : 1;
                    lw[j] = 1.6;
                    text[j] = sr->label;
                    ++j;
                }
                PLFLT lwid, lhei;
                pllegend(&lwid, &lhei, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX,
                         PL_POSITION_RIGHT | PL_POSITION_OUTSIDE, 0.015, 0.0, 0.06, 0, 1, 1, 0, 0,
                         nleg, opt, 0.6, 0.62, 1.6, 0.0, tcol, text, NULL, NULL, NULL, NULL, lcol,
                         lsty, lw, NULL, NULL, NULL, NULL);
            }
            free(opt);
            free(tcol);
            free(lcol);
            free(lsty);
            free(lw);
            free((void *)text);
        }
    }
    if (title) {
        plvpor(0.0, 1.0, 0.0, 1.0);
        plwind(0, 1, 0, 1);
        plcol0(1);
        plschr(0, 0.85);
        plptex(0.5, 0.975, 1, 0, 0.5, title);
    }
}

static int one_device(const char *dev, const char *file, int width, int height, const char *title,
                      int n_panels, const tlbf_plot_panel *panels, tlbf_error *err)
{
    remove(file);
    PLINT strm = 0;
    plmkstrm(&strm);
    if (strm < 0)
        return tlbf_error_set(err, TLBF_EIO, "PLplot: could not open a plot stream for %s", file);
    plsdev(dev);
    plsfnam(file);
    char geom[64];
    snprintf(geom, sizeof geom, "%dx%d", width, height);
    plsetopt("geometry", geom);
    plscmap0n(12);
    for (int i = 0; i < 12; ++i)
        plscol0(i, palette[i][0], palette[i][1], palette[i][2]);
    plfontld(1);
    plinit();
    plfont(1);
    draw(title, n_panels, panels);
    plend1();
    if (!file_nonempty(file))
        return tlbf_error_set(err, TLBF_EIO,
                              "PLplot wrote nothing to %s (is the '%s' driver installed? the PNG "
                              "device needs plplot-driver-cairo)",
                              file, dev);
    return TLBF_OK;
}

/* The PNG device draws text through cairo, pango and fontconfig; fontconfig
 * keeps a process-wide cache that is never freed (libfontconfig allocations at
 * exit, no tlbf frame). Likewise Mesa's OSMesa (core/views renders through it)
 * keeps the framebuffers it made in a list of its own until exit. Tell
 * LeakSanitizer, which CI runs, that these are not tlbf leaks: the sanitizer
 * runtime calls this hook when the program defines it (one per program, so
 * it lives here, in the library every program links). */
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void)
{
    return "leak:libfontconfig.so\nleak:libOSMesa.so\n";
}

int tlbf_plot_write(const char *base, const char *title, int n_panels,
                    const tlbf_plot_panel *panels, int width, int height, tlbf_error *err)
{
    if (!base || n_panels < 1 || !panels)
        return tlbf_error_set(err, TLBF_EINVAL, "tlbf_plot_write: nothing to plot");
    if (width <= 0) width = 900;
    if (height <= 0) height = 60 + 400 * n_panels;
    size_t len = strlen(base) + 8;
    char *file = malloc(len);
    if (!file) return tlbf_error_set(err, TLBF_ENOMEM, "out of memory");
    snprintf(file, len, "%s.svg", base);
    int rc = one_device("svg", file, width, height, title, n_panels, panels, err);
    if (!rc) {
        snprintf(file, len, "%s.png", base);
        rc = one_device("pngcairo", file, width, height, title, n_panels, panels, err);
    }
    free(file);
    return rc;
}
