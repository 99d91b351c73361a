/* Small SVG line plots (svg.h). */
#include "svg.h"

#include <math.h>
#include <string.h>

static const char *const palette[] = {
    "#1f4e9c", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#17becf", "#7f7f7f"
};

enum { MARGIN_L = 78, MARGIN_R = 18, MARGIN_T = 30, MARGIN_B = 46 };

void svg_plot_init(svg_plot_t *p, const char *title, const char *xlabel, const char *ylabel)
{
    memset(p, 0, sizeof *p);
    p->title = title;
    p->xlabel = xlabel;
    p->ylabel = ylabel;
    p->xmin = p->xmax = p->ymin = p->ymax = (double)NAN;
    p->legend = 1;
}

svg_series_t *svg_plot_add(svg_plot_t *p, const double *x, const double *y, size_t n, const char *label)
{
    svg_series_t *s;
    if (p->n >= SVG_MAX_SERIES) {
        return NULL;
    }
    s = &p->s[p->n++];
    memset(s, 0, sizeof *s);
    s->x = x;
    s->y = y;
    s->n = n;
    s->label = label;
    return s;
}

double svg_tick_step(double lo, double hi, int target)
{
    double raw = (hi - lo) / (double)(target > 0 ? target : 5);
    double mag, f;
    if (!(raw > 0.0) || !isfinite(raw)) {
        return 1.0;
    }
    mag = pow(10.0, floor(log10(raw)));
    f = raw / mag;
    return (f < 1.5 ? 1.0 : f < 3.5 ? 2.0 : f < 7.5 ? 5.0 : 10.0) * mag;
}

void svg_write_text(FILE *f, const char *s)
{
    for (; s != NULL && *s != '\0'; s++) {
        switch (*s) {
        case '&': fputs("&amp;", f); break;
        case '<': fputs("&lt;", f); break;
        case '>': fputs("&gt;", f); break;
        case '"': fputs("&quot;", f); break;
        default: fputc(*s, f); break;
        }
    }
}

/* The data range of one axis over all series (finite points only). */
static void data_range(const svg_plot_t *p, int want_y, double *lo, double *hi)
{
    size_t i, k;
    *lo = (double)INFINITY;
    *hi = -(double)INFINITY;
    for (i = 0; i < p->n; i++) {
        const double *v = want_y ? p->s[i].y : p->s[i].x;
        for (k = 0; k < p->s[i].n; k++) {
            if (isfinite(p->s[i].x[k]) && isfinite(p->s[i].y[k])) {
                if (v[k] < *lo) {
                    *lo = v[k];
                }
                if (v[k] > *hi) {
                    *hi = v[k];
                }
            }
        }
    }
    if (!(*lo <= *hi)) {
        *lo = 0.0;
        *hi = 1.0;
    }
}

/* Fill in a missing end from the data and round both out to ticks; returns the tick step. */
static double axis_range(double set_lo, double set_hi, double data_lo, double data_hi, int target,
                         double *lo, double *hi)
{
    double step;
    *lo = isnan(set_lo) ? data_lo : set_lo;
    *hi = isnan(set_hi) ? data_hi : set_hi;
    if (*hi - *lo <= 1e-12 * (fabs(*lo) + fabs(*hi)) || *hi <= *lo) {
        double pad = (*lo != 0.0) ? 0.1 * fabs(*lo) : 1.0;
        *lo -= pad;
        *hi += pad;
    }
    step = svg_tick_step(*lo, *hi, target);
    if (isnan(set_lo)) {
        *lo = step * floor(*lo / step + 1e-9);
    }
    if (isnan(set_hi)) {
        *hi = step * ceil(*hi / step - 1e-9);
    }
    return step;
}

/* Tick label: as many decimals as the step needs, exponent form for big or tiny values. */
static void tick_label(char *buf, size_t len, double v, double step)
{
    int dec = 0;
    if (fabs(v) < 1e-9 * step) {
        v = 0.0;
    }
    if (step >= 1e5 || step < 1e-4) {
        snprintf(buf, len, "%.3g", v);
        return;
    }
    if (step < 1.0) {
        dec = (int)ceil(-log10(step) - 1e-9);
    }
    snprintf(buf, len, "%.*f", dec, v);
}

static unsigned long text_hash(const char *s)
{
    unsigned long h = 2166136261ul;
    for (; s != NULL && *s != '\0'; s++) {
        h = (h ^ (unsigned char)*s) * 16777619ul;
    }
    return h & 0xFFFFFFul;
}

int svg_plot_write(FILE *f, const svg_plot_t *p)
{
    static unsigned serial;
    int w = p->width_px > 0 ? p->width_px : 760, h = p->height_px > 0 ? p->height_px : 280;
    double pw = (double)(w - MARGIN_L - MARGIN_R), ph = (double)(h - MARGIN_T - MARGIN_B);
    double dlo, dhi, x0, x1, y0, y1, xs, ys, v;
    double item_w[SVG_MAX_SERIES], total = 0.0, boxw = 0.0;
    char lab[64], clip[48];
    size_t i, k, rows = 0;

    for (i = 0; i < p->n; i++) {
        size_t l = p->s[i].label != NULL ? strlen(p->s[i].label) : 0;
        item_w[i] = 40.0 + 6.6 * (double)l;
        if (p->s[i].label != NULL) {
            total += item_w[i];
            boxw = item_w[i] > boxw ? item_w[i] : boxw;
            rows++;
        }
    }
    if (p->legend == 4) {
        pw -= boxw + 12.0;   /* the legend gets a column right of the frame */
    }

    data_range(p, 0, &dlo, &dhi);
    xs = axis_range(p->xmin, p->xmax, dlo, dhi, (int)(pw / 90.0), &x0, &x1);
    data_range(p, 1, &dlo, &dhi);
    ys = axis_range(p->ymin, p->ymax, dlo, dhi, (int)(ph / 45.0), &y0, &y1);
    snprintf(clip, sizeof clip, "clip%06lx_%u", text_hash(p->title), serial++);

#define PX(xv) (MARGIN_L + ((xv) - x0) / (x1 - x0) * pw)
#define PY(yv) (MARGIN_T + (y1 - (yv)) / (y1 - y0) * ph)
    fprintf(f, "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" "
               "viewBox=\"0 0 %d %d\" font-family=\"Helvetica, Arial, sans-serif\" font-size=\"12\">\n",
            w, h, w, h);
    fprintf(f, "<rect width=\"%d\" height=\"%d\" fill=\"white\"/>\n", w, h);
    fprintf(f, "<defs><clipPath id=\"%s\"><rect x=\"%d\" y=\"%d\" width=\"%.1f\" height=\"%.1f\"/>"
               "</clipPath></defs>\n", clip, MARGIN_L, MARGIN_T, pw, ph);
    if (p->title != NULL) {
        fprintf(f, "<text x=\"%d\" y=\"18\" font-size=\"14\" font-weight=\"bold\">", MARGIN_L);
        svg_write_text(f, p->title);
        fputs("</text>\n", f);
    }

    /* grid and ticks */
    fputs("<g stroke=\"#e3e3e3\" stroke-width=\"1\">\n", f);
    for (v = x0; v <= x1 + 1e-9 * xs; v += xs) {
        fprintf(f, "<line x1=\"%.1f\" y1=\"%d\" x2=\"%.1f\" y2=\"%.1f\"/>\n", PX(v), MARGIN_T, PX(v),
                MARGIN_T + ph);
    }
    for (v = y0; v <= y1 + 1e-9 * ys; v += ys) {
        fprintf(f, "<line x1=\"%d\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\"/>\n", MARGIN_L, PY(v),
                MARGIN_L + pw, PY(v));
    }
    fputs("</g>\n<g fill=\"#222\">\n", f);
    for (v = x0; v <= x1 + 1e-9 * xs; v += xs) {
        tick_label(lab, sizeof lab, v, xs);
        fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">%s</text>\n", PX(v),
                MARGIN_T + ph + 16.0, lab);
    }
    for (v = y0; v <= y1 + 1e-9 * ys; v += ys) {
        tick_label(lab, sizeof lab, v, ys);
        fprintf(f, "<text x=\"%d\" y=\"%.1f\" text-anchor=\"end\">%s</text>\n", MARGIN_L - 6,
                PY(v) + 4.0, lab);
    }
    fputs("</g>\n", f);
    fprintf(f, "<rect x=\"%d\" y=\"%d\" width=\"%.1f\" height=\"%.1f\" fill=\"none\" stroke=\"#444\"/>\n",
            MARGIN_L, MARGIN_T, pw, ph);
    if (y0 < 0.0 && y1 > 0.0) {
        fprintf(f, "<line x1=\"%d\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#999\"/>\n",
                MARGIN_L, PY(0.0), MARGIN_L + pw, PY(0.0));
    }
    if (p->xlabel != NULL) {
        fprintf(f, "<text x=\"%.1f\" y=\"%d\" text-anchor=\"middle\">", MARGIN_L + pw / 2.0, h - 8);
        svg_write_text(f, p->xlabel);
        fputs("</text>\n", f);
    }
    if (p->ylabel != NULL) {
        fprintf(f, "<text transform=\"translate(16,%.1f) rotate(-90)\" text-anchor=\"middle\">",
                MARGIN_T + ph / 2.0);
        svg_write_text(f, p->ylabel);
        fputs("</text>\n", f);
    }

    /* series */
    fprintf(f, "<g clip-path=\"url(#%s)\" fill=\"none\" stroke-linejoin=\"round\">\n", clip);
    for (i = 0; i < p->n; i++) {
        const svg_series_t *s = &p->s[i];
        const char *col = s->color != NULL ? s->color : palette[i % (sizeof palette / sizeof palette[0])];
        double sw = s->width_px > 0.0 ? s->width_px : 1.5;
        int open = 0;
        if (s->markers) {
            fprintf(f, "<g fill=\"%s\" stroke=\"none\">\n", col);
            for (k = 0; k < s->n; k++) {
                if (isfinite(s->x[k]) && isfinite(s->y[k])) {
                    fprintf(f, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"%.1f\"/>\n", PX(s->x[k]),
                            PY(s->y[k]), 1.5 * sw);
                }
            }
            fputs("</g>\n", f);
            continue;
        }
        for (k = 0; k < s->n; k++) {
            if (!isfinite(s->x[k]) || !isfinite(s->y[k])) {
                if (open) {
                    fputs("\"/>\n", f);
                    open = 0;
                }
                continue;
            }
            if (!open) {
                fprintf(f, "<polyline stroke=\"%s\" stroke-width=\"%.1f\"%s points=\"", col, sw,
                        s->dashed ? " stroke-dasharray=\"6 3\"" : "");
                open = 1;
            }
            fprintf(f, "%.1f,%.1f ", PX(s->x[k]), PY(s->y[k]));
        }
        if (open) {
            fputs("\"/>\n", f);
        }
    }
    fputs("</g>\n", f);

    /* legend: one row in the top margin, right-aligned (1), a box inside the frame (2, 3), or
     * a column right of it (4) */
    if (p->legend != 0 && rows > 0) {
        double lx, ly;
        size_t row = 0;
        if (p->legend != 1) {
            lx = (p->legend == 2) ? MARGIN_L + 8.0
               : (p->legend == 4) ? MARGIN_L + pw + 12.0 : MARGIN_L + pw - boxw - 8.0;
            ly = (p->legend == 3) ? MARGIN_T + ph - 8.0 - 17.0 * (double)rows
               : (p->legend == 4) ? (double)MARGIN_T : MARGIN_T + 8.0;
            fprintf(f, "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"white\" "
                       "fill-opacity=\"0.85\" stroke=\"#bbb\"/>\n", lx, ly, boxw, 17.0 * (double)rows + 6.0);
        } else {
            lx = MARGIN_L + pw - total;
            ly = 18.0 - 14.0;
        }
        for (i = 0; i < p->n; i++) {
            const svg_series_t *s = &p->s[i];
            const char *col = s->color != NULL ? s->color : palette[i % (sizeof palette / sizeof palette[0])];
            double yy = (p->legend == 1) ? 18.0 : ly + 14.0 + 17.0 * (double)row;
            if (s->label == NULL) {
                continue;
            }
            row++;
            if (s->markers) {
                fprintf(f, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"3\" fill=\"%s\"/>\n", lx + 18.0, yy - 4.0, col);
            } else {
                fprintf(f, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"%s\" "
                           "stroke-width=\"%.1f\"%s/>\n", lx + 6.0, yy - 4.0, lx + 30.0, yy - 4.0, col,
                        s->width_px > 0.0 ? s->width_px : 1.5, s->dashed ? " stroke-dasharray=\"6 3\"" : "");
            }
            fprintf(f, "<text x=\"%.1f\" y=\"%.1f\">", lx + 36.0, yy);
            svg_write_text(f, s->label);
            fputs("</text>\n", f);
            if (p->legend == 1) {
                lx += item_w[i];
            }
        }
    }
#undef PX
#undef PY
    fputs("</svg>\n", f);
    return ferror(f) ? -1 : 0;
}
