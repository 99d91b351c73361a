/* sweep: the paper's Figs. 12-16 (section 4), each point evaluated twice: by the fixed-point
 * observer core (firmware/, fed synthetic converter samples) and by the double reference's
 * closed forms (reference.h). Writes DIR/sweep.csv, one SVG per figure and DIR/sweep.html (a
 * fragment for report --include); prints the largest fixed-vs-double difference per figure.
 *
 * A point is (id = 0, iq, wm) held constant. The core sees the phase currents and the angle of
 * a rotor turning at wm, as the converters would quantise them. Its speed estimate and the
 * vehicle speed it integrates need time, so a point runs in two phases: 0.5 s at a launch
 * current while the rotor speeds up to wm in 0.4 s (the PLL follows it: started at speed it
 * would have to pull in first, which takes over a second at 8000 rpm; and vx leaves 0 so that
 * the standstill rule is not in force), then
 * T = 1 s at the point's current. Outputs are the mean over the last 20 ms; the speed of
 * Figs. 13-14 is v0 + (change of the core's vx over T), v0 = wm Rw / G, the paper's "vehicle
 * speed from integrating (24)" for constant inputs. The reference gives v0 + a_cf T. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "calibgen.h"
#include "cli.h"
#include "estimates.h"
#include "observer.h"
#include "params.h"
#include "outfile.h"
#include "recording.h"
#include "sensing.h"
#include "reference.h"
#include "svg.h"

#define ERR_MAX (REC_ERR_MAX + 256)
#define PI_D 3.14159265358979323846
#define RPM (PI_D / 30.0)
#define T_LAUNCH_S 0.5
#define T_RAMP_S 0.4
#define T_POINT_S 1.0
#define T_MEAN_S 0.02
#define N_PTS 25

static const char usage_text[] =
    "usage: sweep [--params FILE] --out-dir DIR\n"
    "  writes DIR/sweep.csv, DIR/fig12.svg .. DIR/fig16c.svg and DIR/sweep.html\n";

/* What each point yields, from either implementation: dwm, tas, fx, fzf, fzr, ax and vx of the
 * estimates (the others stay unused). An est_t, so that one picker serves the points and the
 * full scales. */
typedef est_t point_out_t;

typedef struct {
    double iq_a, wm_radps;
    point_out_t fix, dbl;
} point_t;

/* The sweeps: A = iq varied at fixed speeds, B = speed varied at fixed currents. */
static const double a_rpm[2] = { 1000.0, 6000.0 };
static const double b_iq[4] = { 100.0, 200.0, 300.0, 400.0 };
static point_t sweep_a[2][N_PTS], sweep_b[4][N_PTS];

static void core_point(const params_t *p, const obs_calib_t *c, const obs_scales_t *fs, double iq_a,
                       double wm_radps, point_out_t *o)
{
    static obs_state_t st;
    double ts = 1.0 / p->sensing_pwm_hz, pp = p->motor_poles / 2.0;
    double iq_launch = 0.3 * p->sensing_current_full_scale_a, vx_start = 0.0;
    uint64_t n_launch = (uint64_t)(T_LAUNCH_S / ts), n_point = (uint64_t)(T_POINT_S / ts);
    uint64_t n_mean = (uint64_t)(T_MEAN_S / ts), k;
    point_out_t sum;
    memset(&sum, 0, sizeof sum);
    observer_init(&st, calib_accept(c, NULL));
    for (k = 0; k < n_launch + n_point; k++) {
        /* the rotor accelerates to wm over T_RAMP_S (a PLL tracks that; a start at speed
         * would first have to pull in), then turns steadily */
        double t = ts * (double)k;
        double th = t < T_RAMP_S ? 0.5 * wm_radps / T_RAMP_S * t * t
                                 : wm_radps * (t - 0.5 * T_RAMP_S);
        double the = pp * th;
        double iq = k < n_launch ? iq_launch : iq_a;
        /* inverse Park and Clarke with id = 0 */
        double ia = -iq * sin(the), ib = -iq * sin(the - 2.0 * PI_D / 3.0);
        obs_sample_t in;
        obs_output_t out = { 0 };   /* observer_step leaves the estimators' fields */
        est_t e;
        in.ia_cnt = rec_current_to_cnt(p, ia);
        in.ib_cnt = rec_current_to_cnt(p, ib);
        in.ic_cnt = 0;
        in.three_phase = 0;
        in.theta_cnt = rec_angle_to_cnt(p, th);
        observer_step(&st, c, &in, &out);
        calibgen_to_si(&out, fs, &e);
        if (k == n_launch - 1) {
            vx_start = e.vx;
        }
        if (k + n_mean >= n_launch + n_point) {
            sum.dwm += e.dwm;
            sum.tas += e.tas;
            sum.fx += e.fx;
            sum.fzf += e.fzf;
            sum.fzr += e.fzr;
            sum.ax += e.ax;
        }
        if (k == n_launch + n_point - 1) {
            sum.vx = e.vx - vx_start;
        }
    }
    o->dwm = sum.dwm / (double)n_mean;
    o->tas = sum.tas / (double)n_mean;
    o->fx = sum.fx / (double)n_mean;
    o->fzf = sum.fzf / (double)n_mean;
    o->fzr = sum.fzr / (double)n_mean;
    o->ax = sum.ax / (double)n_mean;
    o->vx = wm_radps * p->vehicle_wheel_radius_m / p->vehicle_gear_ratio + sum.vx;
}

static void ref_point(const params_t *p, double iq_a, double wm_radps, point_out_t *o)
{
    est_t e;
    ref_closed_forms(p, 0.0, iq_a, wm_radps, &e);
    o->dwm = e.dwm;
    o->tas = e.tas;
    o->fx = e.fx;
    o->fzf = e.fzf;
    o->fzr = e.fzr;
    o->ax = e.ax;
    o->vx = wm_radps * p->vehicle_wheel_radius_m / p->vehicle_gear_ratio + e.ax * T_POINT_S;
}

/* --- figures --------------------------------------------------------------------------------- */

typedef enum { X_IQ, X_WM_RPM, X_DWM } xsel_t;
typedef enum { Y_AX, Y_VX, Y_FX, Y_FZF, Y_FZR } ysel_t;

static double pick_y(const est_t *o, ysel_t y)
{
    switch (y) {
    case Y_AX: return o->ax;
    case Y_VX: return o->vx;
    case Y_FX: return o->fx;
    case Y_FZF: return o->fzf;
    default: return o->fzr;
    }
}

static double pick_x(const point_t *pt, xsel_t x)
{
    return x == X_IQ ? pt->iq_a : x == X_WM_RPM ? pt->wm_radps / RPM : pt->dbl.dwm;
}

/* Largest |fixed - double| of one figure, in % of the signal's full scale. */
typedef struct {
    const char *name;
    double max_pct;
} figdiff_t;

static figdiff_t diffs[16];
static size_t n_diffs;

/* One figure: for each curve (a row of points and a y signal) the reference as a line and the
 * core as markers in the same colour. */
static int figure(const char *dir, const char *file, const char *title, const char *xlabel,
                  const char *ylabel, point_t rows[][N_PTS], size_t n_rows, const char *const *row_label,
                  xsel_t xs, const ysel_t *ys, size_t n_ys, const obs_scales_t *fs, FILE *html)
{
    enum { MAX_CURVES = SVG_MAX_SERIES / 2 };
    static double bx[MAX_CURVES][N_PTS], bd[MAX_CURVES][N_PTS], bf[MAX_CURVES][N_PTS];
    static char labels[MAX_CURVES][64];
    static const char *const colors[] = { "#1f4e9c", "#d62728", "#2ca02c", "#ff7f0e" };
    static const char *const ynames[] = { "ax", "vx", "Fx", "Fzf", "Fzr" };
    char path[4096], err[ERR_MAX];
    outfile_t out;
    svg_plot_t p;
    size_t y, r, k, nc = 0, c;
    double maxd = 0.0;
    svg_plot_init(&p, title, xlabel, ylabel);
    p.width_px = 900;
    p.height_px = 340;
    p.legend = 4;
    for (y = 0; y < n_ys; y++) {
        for (r = 0; r < n_rows && nc < MAX_CURVES; r++, nc++) {
            svg_series_t *s;
            for (k = 0; k < N_PTS; k++) {
                double d = pick_y(&rows[r][k].fix, ys[y]) - pick_y(&rows[r][k].dbl, ys[y]);
                bx[nc][k] = pick_x(&rows[r][k], xs);
                bd[nc][k] = pick_y(&rows[r][k].dbl, ys[y]);
                bf[nc][k] = pick_y(&rows[r][k].fix, ys[y]);
                maxd = fmax(maxd, 100.0 * fabs(d) / pick_y(fs, ys[y]));
            }
            snprintf(labels[nc], sizeof labels[0], "%s%s%s", n_ys > 1 ? ynames[ys[y]] : "",
                     n_ys > 1 ? ", " : "", row_label[r]);
            s = svg_plot_add(&p, bx[nc], bd[nc], N_PTS, labels[nc]);
            s->color = colors[nc % 4];
            s->dashed = (y == 1);
        }
    }
    for (c = 0; c < nc; c++) {
        svg_series_t *s = svg_plot_add(&p, bx[c], bf[c], N_PTS,
                                       c == 0 ? "markers: fixed-point core" : NULL);
        s->color = colors[c % 4];
        s->markers = 1;
        s->width_px = 1.5;
    }
    snprintf(path, sizeof path, "%s/%s.svg", dir, file);
    if (outfile_open(&out, path, "w", err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return -1;
    }
    if (svg_plot_write(out.f, &p) != 0 || outfile_commit(&out, err, sizeof err) != 0) {
        fprintf(stderr, "sweep: %s: write failed\n", path);
        return -1;
    }
    fputs("<div class=\"fig\">\n", html);
    if (svg_plot_write(html, &p) != 0) {
        return -1;
    }
    fputs("</div>\n", html);
    diffs[n_diffs].name = file;
    diffs[n_diffs++].max_pct = maxd;
    return 0;
}

static int write_csv(const char *dir, const params_t *p)
{
    char path[4096], err[ERR_MAX];
    outfile_t out;
    size_t r, k;
    snprintf(path, sizeof path, "%s/sweep.csv", dir);
    if (outfile_open(&out, path, "w", err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return -1;
    }
    fprintf(out.f, "# sweep: id = 0; pwm_hz=%.9g; speed = wm Rw/G + integral of ax over %.3g s\n",
            p->sensing_pwm_hz, T_POINT_S);
    fputs("sweep,id_A,iq_A,wm_radps,rpm,dwm_fixed,dwm_double,Tas_fixed,Tas_double,Fx_fixed,Fx_double,"
          "Fzf_fixed,Fzf_double,Fzr_fixed,Fzr_double,ax_fixed,ax_double,vx_fixed,vx_double\n", out.f);
    for (r = 0; r < 6; r++) {
        for (k = 0; k < N_PTS; k++) {
            const point_t *pt = r < 2 ? &sweep_a[r][k] : &sweep_b[r - 2][k];
            fprintf(out.f, "%s,0,%.6g,%.9g,%.6g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n",
                    r < 2 ? "A_iq" : "B_speed", pt->iq_a, pt->wm_radps, pt->wm_radps / RPM,
                    pt->fix.dwm, pt->dbl.dwm, pt->fix.tas, pt->dbl.tas, pt->fix.fx, pt->dbl.fx,
                    pt->fix.fzf, pt->dbl.fzf, pt->fix.fzr, pt->dbl.fzr, pt->fix.ax, pt->dbl.ax,
                    pt->fix.vx, pt->dbl.vx);
        }
    }
    if (outfile_commit(&out, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return -1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    const char *params_path = NULL, *dir = NULL;
    static const char *const a_lab[2] = { "1000 rpm", "6000 rpm" };
    static const char *const b_lab[4] = { "iq 100 A", "iq 200 A", "iq 300 A", "iq 400 A" };
    static const ysel_t y_ax[1] = { Y_AX }, y_vx[1] = { Y_VX }, y_fx[1] = { Y_FX };
    static const ysel_t y_fz[2] = { Y_FZF, Y_FZR };
    params_t p;
    obs_calib_t calib;
    obs_scales_t fs;
    outfile_t html;
    char err[ERR_MAX], path[4096];
    double iq_max, wm_max;
    size_t r, k;
    int rc = 0;

    {
        const cli_opt_t opts[] = {
            { "--params", &params_path },
            { "--out-dir", &dir },
            { NULL, NULL }
        };
        int args = cli_args("sweep", usage_text, argc, argv, opts);
        if (args != 0) {
            return args == 1 ? 0 : args;
        }
    }
    if (dir == NULL) {
        fprintf(stderr, "sweep: --out-dir is required\n%s", usage_text);
        return 2;
    }
    if (cli_load_calib(params_path, &p, NULL, &calib, &fs) != 0) {
        return 2;
    }

    /* currents up to 60 % of full scale, speeds up to 8000 rpm or the envelope */
    iq_max = 0.6 * p.sensing_current_full_scale_a;
    wm_max = fmin(8000.0 * RPM, 0.95 * p.sensing_max_speed_radps);
    for (r = 0; r < 2; r++) {
        for (k = 0; k < N_PTS; k++) {
            point_t *pt = &sweep_a[r][k];
            pt->iq_a = iq_max * (double)k / (N_PTS - 1);
            pt->wm_radps = fmin(a_rpm[r] * RPM, wm_max);
            core_point(&p, &calib, &fs, pt->iq_a, pt->wm_radps, &pt->fix);
            ref_point(&p, pt->iq_a, pt->wm_radps, &pt->dbl);
        }
    }
    for (r = 0; r < 4; r++) {
        for (k = 0; k < N_PTS; k++) {
            point_t *pt = &sweep_b[r][k];
            pt->iq_a = fmin(b_iq[r], iq_max);
            pt->wm_radps = wm_max * (double)k / (N_PTS - 1);
            core_point(&p, &calib, &fs, pt->iq_a, pt->wm_radps, &pt->fix);
            ref_point(&p, pt->iq_a, pt->wm_radps, &pt->dbl);
        }
    }
    if (write_csv(dir, &p) != 0) {
        return 1;
    }
    snprintf(path, sizeof path, "%s/sweep.html", dir);
    if (outfile_open(&html, path, "w", err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    fputs("<h2>Figs. 12-16: the closed forms swept (section 4)</h2>\n"
          "<p>id = 0. Lines: the double reference's closed forms; markers: the fixed-point core fed "
          "the converter samples of that operating point (mean of its last 20 ms). Speeds are the "
          "starting speed wm Rw/G plus the integral of ax over 1 s. Rotor acceleration (Figs. 15c, "
          "16c) is the dwm of (18) along the speed sweep at constant iq. Data: "
          "<code>sweep.csv</code>.</p>\n", html.f);
    rc |= figure(dir, "fig12", "Fig. 12  Vehicle acceleration vs q-axis current", "iq (A)",
                 "ax (m/s^2)", sweep_a, 2, a_lab, X_IQ, y_ax, 1, &fs, html.f);
    rc |= figure(dir, "fig13a", "Fig. 13(a)  Vehicle speed vs q-axis current, 1000 rpm", "iq (A)",
                 "vx (m/s)", sweep_a, 1, a_lab, X_IQ, y_vx, 1, &fs, html.f);
    rc |= figure(dir, "fig13b", "Fig. 13(b)  Vehicle speed vs q-axis current, 6000 rpm", "iq (A)",
                 "vx (m/s)", sweep_a + 1, 1, a_lab + 1, X_IQ, y_vx, 1, &fs, html.f);
    rc |= figure(dir, "fig14", "Fig. 14  Vehicle speed vs rotor speed", "rotor speed (rpm)",
                 "vx (m/s)", sweep_b, 4, b_lab, X_WM_RPM, y_vx, 1, &fs, html.f);
    rc |= figure(dir, "fig15a", "Fig. 15(a)  Tractive force vs q-axis current", "iq (A)", "Fx (N)",
                 sweep_a, 2, a_lab, X_IQ, y_fx, 1, &fs, html.f);
    rc |= figure(dir, "fig15b", "Fig. 15(b)  Tractive force vs rotor speed", "rotor speed (rpm)",
                 "Fx (N)", sweep_b, 4, b_lab, X_WM_RPM, y_fx, 1, &fs, html.f);
    rc |= figure(dir, "fig15c", "Fig. 15(c)  Tractive force vs rotor acceleration",
                 "rotor acceleration dwm/dt (rad/s^2)", "Fx (N)", sweep_b, 4, b_lab, X_DWM, y_fx, 1,
                 &fs, html.f);
    rc |= figure(dir, "fig16a", "Fig. 16(a)  Vertical forces vs q-axis current", "iq (A)",
                 "Fzf, Fzr (N)", sweep_a, 2, a_lab, X_IQ, y_fz, 2, &fs, html.f);
    rc |= figure(dir, "fig16b", "Fig. 16(b)  Vertical forces vs rotor speed", "rotor speed (rpm)",
                 "Fzf, Fzr (N)", sweep_b, 2, b_lab, X_WM_RPM, y_fz, 2, &fs, html.f);
    rc |= figure(dir, "fig16c", "Fig. 16(c)  Vertical forces vs rotor acceleration",
                 "rotor acceleration dwm/dt (rad/s^2)", "Fzf, Fzr (N)", sweep_b, 2, b_lab, X_DWM, y_fz,
                 2, &fs, html.f);
    fputs("<table><tr><th>figure</th><th>max |fixed - double| (% FS)</th></tr>\n", html.f);
    printf("sweep: fixed-point core vs double reference, max |difference| in %% of full scale\n");
    for (k = 0; k < n_diffs; k++) {
        fprintf(html.f, "<tr><td>%s</td><td>%.4f</td></tr>\n", diffs[k].name, diffs[k].max_pct);
        printf("  %-7s %.4f\n", diffs[k].name, diffs[k].max_pct);
    }
    fputs("</table>\n", html.f);
    if (rc != 0) {
        outfile_abort(&html, "sweep: a figure failed");
        return 1;
    }
    if (outfile_commit(&html, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    return 0;
}
