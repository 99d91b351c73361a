/* Small SVG line plots for the reports (no packages): a frame with ticks and grid at round
 * values, axis titles with units, one polyline (or marker set) per series and a legend.
 *
 * Usage: svg_plot_init(), svg_plot_add() per series (the arrays are not copied and must live
 * until svg_plot_write()), svg_plot_write(). Axis ranges come from the data unless set. */
#ifndef SVG_H
#define SVG_H

#include <stddef.h>
#include <stdio.h>

#define SVG_MAX_SERIES 8

typedef struct {
    const double *x, *y;
    size_t n;
    const char *label;    /* NULL: not in the legend */
    const char *color;    /* CSS colour; NULL: the palette's next */
    double width_px;      /* stroke width; 0: 1.5 */
    int dashed;
    int markers;          /* 1: small circles at the points, no line */
} svg_series_t;

typedef struct {
    const char *title;
    const char *xlabel, *ylabel;   /* quantity and unit, e.g. "time (s)" */
    double xmin, xmax, ymin, ymax; /* NAN: from the data (rounded out to ticks) */
    int width_px, height_px;       /* 0: 760 x 280 */
    int legend;                    /* 0 none, 1 a row above the frame (default), inside it: 2 top
                                    * left, 3 bottom right; 4 a column right of it */
    svg_series_t s[SVG_MAX_SERIES];
    size_t n;
} svg_plot_t;

void svg_plot_init(svg_plot_t *p, const char *title, const char *xlabel, const char *ylabel);

/* Add a series; returns it (for colour, width, dashes) or NULL when the plot is full. */
svg_series_t *svg_plot_add(svg_plot_t *p, const double *x, const double *y, size_t n, const char *label);

/* Write the <svg> element. 0, or -1 on a write error. Non-finite points break the line. */
int svg_plot_write(FILE *f, const svg_plot_t *p);

/* Round tick spacing (1, 2 or 5 times a power of ten) giving about `target` intervals. */
double svg_tick_step(double lo, double hi, int target);

/* Text with &, <, > and quotes escaped for XML. */
void svg_write_text(FILE *f, const char *s);

#endif
