/* report: the paper's section 3.3 from a plant recording. Replays the recording through the
 * HAL stub and the fixed-point observer (as replay does), compares every estimate with the
 * plant's truth columns, prints max and RMS errors in % of full scale, and writes an HTML page
 * with Figs. 9-11 as inline SVG (plus an HTML fragment such as sweep's, if given).
 * With --est (the estimates CSV that replay wrote from the same recording) it also plots the
 * real-drive estimates that the CSV and the recording both have, by column name: vehicle mass
 * (mass_kg), road grade (grade_rad) and friction-brake force (Fbrake_N); the others are skipped.
 * On the same rows it scores issue 9's target metrics (score.h: build/host/estscore's lines).
 * --summary FILE: what was simulated (the car, the drive, the keys the params file sets) and
 * those metrics, on a screen, for make run (mk/drive.sh). Bad input: message, exit 2. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "calibgen.h"
#include "cli.h"
#include "estcsv.h"
#include "estread.h"
#include "hal_host.h"
#include "params.h"
#include "plant.h"
#include "pwm_task.h"
#include "outfile.h"
#include "recording.h"
#include "score.h"
#include "svg.h"

#define ERR_MAX (REC_ERR_MAX + 256)
#define MPS_PER_MPH 0.44704
#define N_BUCKETS 1500      /* plot resolution: min and max of each trace per bucket */

static const char usage_text[] =
    "usage: report [--params FILE] --rec REC [--est EST.csv] [--include FRAG.html]\n"
    "              --out REPORT.html [--title TEXT] [--summary FILE]\n"
    "  --rec REC          a plant recording (plant --out), CSV or binary\n"
    "  --est EST.csv      the estimates replay wrote from REC (any --every): its mass_kg,\n"
    "                     grade_rad and Fbrake_N columns, where present, against the truth\n"
    "  --include FILE     an HTML fragment appended to the page (e.g. sweep --html)\n"
    "  --out FILE         the HTML report (- = stdout)\n"
    "  --summary FILE     the car, the drive, the params file's keys and, with --est, the\n"
    "                     target metrics (as estscore prints them): one screen\n"
    "Prints the observer-vs-plant error table (max and RMS in % of full scale) on stdout.\n";

/* The six signals of the paper's Fig. 11, in its panel order. */
static const struct {
    int sig;
    const char *panel, *name;
} fig11[6] = {
    { SIG_tas, "(a)", "axle-shaft torque Tas" },
    { SIG_fx,  "(b)", "tractive force Fx" },
    { SIG_fzf, "(c)", "front vertical force Fzf" },
    { SIG_fzr, "(d)", "rear vertical force Fzr" },
    { SIG_vx,  "(e)", "vehicle speed vx" },
    { SIG_ax,  "(f)", "vehicle acceleration ax" },
};

/* The real-drive estimates, by their estimates-CSV column (= the recording's truth column). */
#define N_DRV 3
static const struct {
    const char *col, *name, *unit;
    double scale;   /* plotted and tabled in unit = scale * SI */
} drv[N_DRV] = {
    { "mass_kg",   "vehicle mass m",         "kg",  1.0 },
    { "grade_rad", "road grade",             "deg", 57.295779513082320876798 },
    { "Fbrake_N",  "friction-brake force",   "N",   1.0 },
};
#define DRV_SETTLE_S 120.0   /* "after 120 s of driving" (issue 9's targets) */

/* Traces kept for the plots, as min/max per time bucket. */
enum { TR_VCMD, TR_VX, TR_SOC, TR_VBAT, TR_IBAT, TR_PBAT, TR_PLANT, TR_OBS = TR_PLANT + 6,
       TR_ERR = TR_OBS + 6, TR_DRV = TR_ERR + 6, N_TR = TR_DRV + 3 * N_DRV };

typedef struct {
    double max, at_t_s;
    double sum_sq;
    uint64_t n;
} errstat_t;

static void errstat_add(errstat_t *s, double e, double t_s)
{
    double a = fabs(e);
    if (a > s->max || s->n == 0) {
        s->max = a;
        s->at_t_s = t_s;
    }
    s->sum_sq += e * e;
    s->n++;
}

static double errstat_rms(const errstat_t *s)
{
    return s->n > 0 ? sqrt(s->sum_sq / (double)s->n) : 0.0;
}

/* Everything the per-sample hook needs (the hook takes no arguments). */
static struct {
    rec_reader_t *rec;
    obs_scales_t fs;
    int truth[N_SIG];
    int col_vcmd, col_soc, col_vbat, col_ibat, col_flags;
    errstat_t all[N_SIG], moving[N_SIG], rest[N_SIG];
    double t0_s, t_last_s, bucket_s;
    double track_max_mps, track_at_s, soc_first, soc_last, e_out_j, e_in_j, ts_s, vx_top_mps;
    double vbat_min, vbat_max, ibat_min, ibat_max;
    uint64_t n_rest;
    /* --est: the estimates CSV, its row for the current sample, and the pairs it has */
    estread_t est;
    int have_est, est_pending, est_failed;
    char est_err[ERR_MAX];
    int drv_est[N_DRV], drv_truth[N_DRV];      /* columns, -1 if absent */
    errstat_t drv_all[N_DRV], drv_settled[N_DRV], drv_braking[N_DRV];
    double drv_last_err[N_DRV], drv_last_truth[N_DRV], drv_peak[N_DRV];
    /* estscore's metrics on the same rows, when both files have its columns */
    int scored, sc_est[SC_N_ALL], sc_truth[SC_N_ALL], col_slip, sc_flags;
    score_t score;
    size_t n_buckets, cap_buckets;
    double *lo, *hi;     /* [bucket * N_TR + trace] */
    int oom, progress;
} run;

/* What the score kept, at exit. */
static void score_release(void)
{
    score_free(&run.score);
}

static double extra(int col)
{
    return col >= 0 ? rec_extra_value(run.rec, (size_t)col) : (double)NAN;
}

static void trace_add(size_t b, int tr, double v)
{
    double *lo = &run.lo[b * N_TR + (size_t)tr], *hi = &run.hi[b * N_TR + (size_t)tr];
    if (!(v >= *lo)) {
        *lo = v;
    }
    if (!(v <= *hi)) {
        *hi = v;
    }
}

static size_t bucket_of(double t_s)
{
    double x = (t_s - run.t0_s) / run.bucket_s;
    size_t b = x > 0.0 ? (size_t)x : 0u, k;
    if (b >= run.cap_buckets) {
        size_t cap = 2u * b + 16u;
        double *lo = realloc(run.lo, cap * N_TR * sizeof *lo), *hi;
        if (lo == NULL) {
            run.oom = 1;
            return SIZE_MAX;
        }
        run.lo = lo;
        hi = realloc(run.hi, cap * N_TR * sizeof *hi);
        if (hi == NULL) {
            run.oom = 1;
            return SIZE_MAX;
        }
        run.hi = hi;
        for (k = run.cap_buckets * N_TR; k < cap * N_TR; k++) {
            run.lo[k] = NAN;
            run.hi[k] = NAN;
        }
        run.cap_buckets = cap;
    }
    if (b + 1 > run.n_buckets) {
        run.n_buckets = b + 1;
    }
    return b;
}

static void est_advance(void)
{
    int rc = estread_next(&run.est, run.est_err, sizeof run.est_err);
    run.est_pending = rc == 1;
    run.est_failed |= rc < 0;
}

/* The estimates row of this sample, if the CSV has one (rows at other samples: --every).
 * Braking, as estscore counts it: the friction brakes act (truth Fbrake > 0, moving or holding
 * the car at rest) or the estimate says they do (a brake force where none acts is an error). */
static void drv_sample(double t, int at_rest, size_t b)
{
    int i, braking, col_fb = run.drv_truth[2], est_fb = run.drv_est[2];
    while (run.est_pending && run.est.val[0] < t - 0.5 * run.ts_s) {
        est_advance();
    }
    if (!run.est_pending || run.est.val[0] > t + 0.5 * run.ts_s) {
        return;
    }
    braking = (col_fb >= 0 && extra(col_fb) > 0.0) || (est_fb >= 0 && run.est.val[est_fb] > 0.0);
    if (run.scored) {
        double tv[SC_N_ALL], ev[SC_N_ALL];
        for (i = 0; i < SC_N_ALL; i++) {
            int both = run.sc_truth[i] >= 0 && run.sc_est[i] >= 0;
            tv[i] = both ? extra(run.sc_truth[i]) : (double)NAN;
            ev[i] = both ? run.est.val[run.sc_est[i]] : (double)NAN;
        }
        score_row(&run.score, t, tv, ev, extra(run.col_slip),
                  run.sc_flags >= 0 ? run.est.val[run.sc_flags] : (double)NAN);
    }
    for (i = 0; i < N_DRV; i++) {
        double e, tv;
        if (run.drv_est[i] < 0 || run.drv_truth[i] < 0) {
            continue;
        }
        tv = extra(run.drv_truth[i]) * drv[i].scale;
        e = run.est.val[run.drv_est[i]] * drv[i].scale - tv;
        errstat_add(&run.drv_all[i], e, t);
        if (!at_rest && t - run.t0_s >= DRV_SETTLE_S) {
            errstat_add(&run.drv_settled[i], e, t);
        }
        if (braking) {
            errstat_add(&run.drv_braking[i], e, t);
        }
        run.drv_last_err[i] = e;
        run.drv_last_truth[i] = tv;
        run.drv_peak[i] = fmax(run.drv_peak[i], fabs(tv));
        if (b != SIZE_MAX) {
            trace_add(b, TR_DRV + 3 * i, tv);
            trace_add(b, TR_DRV + 3 * i + 1, tv + e);
            trace_add(b, TR_DRV + 3 * i + 2, e);
        }
    }
    est_advance();
}

static void on_sample(void)
{
    uint64_t k = hal_host_index();
    double t = hal_host_time_s(), vo[N_SIG], vt[N_SIG], vcmd, soc, vbat, ibat;
    est_t e;
    int at_rest;
    size_t i, b;

    calibgen_to_si(pwm_task_output(), &run.fs, &e);
    est_values(&e, vo);
    for (i = 0; i < N_SIG; i++) {
        vt[i] = extra(run.truth[i]);
    }
    at_rest = run.col_flags >= 0 ? (((unsigned)extra(run.col_flags)) & PLANT_F_STUCK) != 0
                                 : vt[SIG_vx] == 0.0;
    run.n_rest += (uint64_t)at_rest;
    for (i = 0; i < N_SIG; i++) {
        if (run.truth[i] >= 0) {
            double d = vo[i] - vt[i];
            errstat_add(&run.all[i], d, t);
            errstat_add(at_rest ? &run.rest[i] : &run.moving[i], d, t);
        }
    }
    vcmd = extra(run.col_vcmd);
    soc = extra(run.col_soc);
    vbat = extra(run.col_vbat);
    ibat = extra(run.col_ibat);
    if (k == 0) {
        run.soc_first = soc;
        run.t0_s = t;   /* buckets and reported times count from the first sample */
    }
    run.soc_last = soc;
    run.vx_top_mps = fmax(run.vx_top_mps, vt[SIG_vx]);
    if (fabs(vt[SIG_vx] - vcmd) > run.track_max_mps) {
        run.track_max_mps = fabs(vt[SIG_vx] - vcmd);
        run.track_at_s = t;
    }
    if (vbat * ibat > 0.0) {
        run.e_out_j += vbat * ibat * run.ts_s;
    } else {
        run.e_in_j -= vbat * ibat * run.ts_s;
    }
    run.vbat_min = fmin(run.vbat_min, vbat);
    run.vbat_max = fmax(run.vbat_max, vbat);
    run.ibat_min = fmin(run.ibat_min, ibat);
    run.ibat_max = fmax(run.ibat_max, ibat);

    b = bucket_of(t);
    if (b != SIZE_MAX) {
        trace_add(b, TR_VCMD, vcmd);
        trace_add(b, TR_VX, vt[SIG_vx]);
        trace_add(b, TR_SOC, 100.0 * soc);
        trace_add(b, TR_VBAT, vbat);
        trace_add(b, TR_IBAT, ibat);
        trace_add(b, TR_PBAT, 1e-3 * vbat * ibat);
        for (i = 0; i < 6; i++) {
            int s = fig11[i].sig;
            trace_add(b, TR_PLANT + (int)i, vt[s]);
            trace_add(b, TR_OBS + (int)i, vo[s]);
            trace_add(b, TR_ERR + (int)i, vo[s] - vt[s]);
        }
    }
    if (run.have_est) {
        drv_sample(t, at_rest, b);
    }
    if (run.progress && (k & 0x3ffffu) == 0) {
        fprintf(stderr, "\rreport: %.1f s", t - run.t0_s);
    }
    run.t_last_s = t;
}

/* --- output ---------------------------------------------------------------------------------- */

static double fs_of(int sig)
{
    double v[N_SIG];
    est_values(&run.fs, v);
    return v[sig];
}

/* The real-drive estimates' table: text (html 0) or HTML rows (html 1). */
static void drv_table(FILE *f, int html)
{
    int i;
    if (html) {
        fputs("<table><tr><th>estimate</th><th>unit</th><th>max |error|</th><th>at t (s)</th>"
              "<th>RMS</th><th>RMS moving after 120 s</th><th>RMS while braking (% of peak)</th>"
              "<th>error at the end</th><th>(% of the truth)</th></tr>\n", f);
    } else {
        fprintf(f, "real drive: estimates CSV vs plant (%s)\n", run.est.path);
        fprintf(f, "  %-10s %-4s %10s %9s %10s %10s %12s %10s %9s\n", "estimate", "unit", "max |err|",
                "at t (s)", "RMS", "RMS>120s", "brake %peak", "end err", "end %");
    }
    for (i = 0; i < N_DRV; i++) {
        const errstat_t *a = &run.drv_all[i];
        double peak = run.drv_peak[i];
        double brk = peak > 0.0 ? 100.0 * errstat_rms(&run.drv_braking[i]) / peak : 0.0;
        double end_pct = run.drv_last_truth[i] != 0.0
                       ? 100.0 * run.drv_last_err[i] / fabs(run.drv_last_truth[i]) : 0.0;
        if (run.drv_est[i] < 0 || run.drv_truth[i] < 0) {
            if (!html) {
                fprintf(f, "  %-10s skipped: no column %s in %s\n", drv[i].col, drv[i].col,
                        run.drv_est[i] < 0 ? "the estimates" : "the recording");
            }
            continue;
        }
        fprintf(f, html ? "<tr><td>%s</td><td>%s</td><td>%.4g</td><td>%.3f</td><td>%.4g</td>"
                          "<td>%.4g</td><td>%.3g</td><td>%.4g</td><td>%.3g</td></tr>\n"
                        : "  %-10s %-4s %10.4g %9.3f %10.4g %10.4g %12.3g %10.4g %9.3g\n",
                drv[i].col, drv[i].unit, a->max, a->at_t_s - run.t0_s, errstat_rms(a),
                errstat_rms(&run.drv_settled[i]), brk, run.drv_last_err[i], end_pct);
    }
    if (html) {
        fputs("</table>\n", f);
    }
}

/* estscore's lines, or why there are none. */
static void score_table(FILE *f, const char *indent)
{
    if (run.scored) {
        (void)score_print(f, &run.score, indent);
    } else {
        fprintf(f, "%sestscore: skipped: the estimates or the recording lack its columns\n",
                indent);
    }
}

static void print_table(FILE *f, uint64_t n)
{
    size_t i;
    fprintf(f, "paper: observer (fixed point) vs plant, %llu samples (%.1f s); errors in %% of full scale\n",
            (unsigned long long)n, run.t_last_s - run.t0_s);
    fprintf(f, "  %-8s %10s %-5s %10s %9s %10s %10s %10s\n", "signal", "full scale", "unit",
            "max %FS", "at t (s)", "RMS %FS", "RMS moving", "RMS rest");
    for (i = 0; i < 6; i++) {
        int s = fig11[i].sig;
        double fs = fs_of(s);
        if (run.truth[s] < 0) {
            continue;
        }
        fprintf(f, "  %-8s %10.6g %-5s %10.4f %9.3f %10.4f %10.4f %10.4f\n", sig_col[s], fs, sig_unit[s],
                100.0 * run.all[s].max / fs, run.all[s].at_t_s - run.t0_s, 100.0 * errstat_rms(&run.all[s]) / fs,
                100.0 * errstat_rms(&run.moving[s]) / fs, 100.0 * errstat_rms(&run.rest[s]) / fs);
    }
    fprintf(f, "paper: plant tracking max |vx - v_cmd| %.3f m/s (%.3f mph) at t = %.2f s; "
               "SOC %.3f %% -> %.3f %% (drop %.3f points = %.2f %% of the initial value; paper: about 3.5 %%)\n",
            run.track_max_mps, run.track_max_mps / MPS_PER_MPH, run.track_at_s - run.t0_s,
            100.0 * run.soc_first, 100.0 * run.soc_last, 100.0 * (run.soc_first - run.soc_last),
            100.0 * (run.soc_first - run.soc_last) / run.soc_first);
    if (run.have_est) {
        drv_table(f, 0);
        score_table(f, "  ");
    }
}

/* The params file's own keys (not its defaults'), "section.key = value unit", wrapped. */
static void params_set(FILE *f, const params_t *p, const params_src_t *src)
{
    static const char indent[] = "            ";
    size_t k, col = 0;
    int any = 0;
    fprintf(f, "params:     %s", src->file);
    col = strlen(indent) + strlen(src->file);
    for (k = 0; k < PARAM_KEY_COUNT; k++) {
        const param_key_t *pk = &param_keys[k];
        char item[160];
        int n;
        if (src->line[k] == 0) {
            continue;
        }
        n = snprintf(item, sizeof item, "%s %s.%s = %g%s%s", any ? "," : " sets", pk->section,
                     pk->key, *(const double *)(const void *)((const char *)p + pk->offset),
                     strcmp(pk->unit, "-") == 0 ? "" : " ", strcmp(pk->unit, "-") == 0 ? "" : pk->unit);
        if (any && col + (size_t)n > 100) {
            fprintf(f, ",\n%s", indent);
            col = strlen(indent);
            fputs(item + 2, f);
            col += (size_t)n - 2;
        } else {
            fputs(item, f);
            col += (size_t)n;
        }
        any = 1;
    }
    fputs(any ? "\n" : " (every key at its default)\n", f);
}

static void write_summary(FILE *f, const char *title, const params_t *p, const params_src_t *src)
{
    double m = p->vehicle_mass_kg + p->load_payload_kg;
    fprintf(f, "%s\n", title);
    fprintf(f, "car:        %.1f kg", m);
    if (p->load_payload_kg != 0.0) {
        fprintf(f, " = the observer's %.1f kg %+.1f kg of payload it must find", p->vehicle_mass_kg,
                p->load_payload_kg);
    }
    fprintf(f, "; Rw %g m, G %g\n", p->vehicle_wheel_radius_m, p->vehicle_gear_ratio);
    fprintf(f, "drive:      %.1f s at %.0f kHz, top speed %.2f m/s, tracked within %.3f m/s; "
               "SOC %.1f -> %.1f %%\n", run.t_last_s - run.t0_s, 1e-3 / run.ts_s,
            run.vx_top_mps, run.track_max_mps, 100.0 * run.soc_first, 100.0 * run.soc_last);
    params_set(f, p, src);
    if (run.have_est) {
        fprintf(f, "estimators vs the plant's truth, on the estimates rows (build/host/estscore):\n");
        score_table(f, "  ");
    }
}

/* One min/max trace as a polyline: at each bucket centre the min then the max. */
static size_t band(int tr, double *x, double *y)
{
    size_t b, n = 0;
    for (b = 0; b < run.n_buckets; b++) {
        double xc = (double)b * run.bucket_s + 0.5 * run.bucket_s;
        double lo = run.lo[b * N_TR + (size_t)tr], hi = run.hi[b * N_TR + (size_t)tr];
        x[n] = xc;
        y[n++] = lo;
        x[n] = xc;
        y[n++] = hi;
    }
    return n;
}

typedef struct {
    int tr;
    const char *label, *color;
    double width;
    int dashed;
} line_t;

static int plot(FILE *f, const char *title, const char *ylabel, const line_t *lines, size_t nl,
                double *xbuf, double *ybuf, int height, int legend)
{
    svg_plot_t p;
    size_t i, n = 2 * run.n_buckets;
    svg_plot_init(&p, title, "time (s)", ylabel);
    p.xmin = 0.0;
    p.xmax = (double)run.n_buckets * run.bucket_s;
    p.height_px = height;
    p.width_px = 900;
    p.legend = legend;
    for (i = 0; i < nl; i++) {
        svg_series_t *s;
        (void)band(lines[i].tr, xbuf + i * n, ybuf + i * n);
        s = svg_plot_add(&p, xbuf + i * n, ybuf + i * n, n, lines[i].label);
        s->color = lines[i].color;
        s->width_px = lines[i].width;
        s->dashed = lines[i].dashed;
    }
    fputs("<div class=\"fig\">\n", f);
    if (svg_plot_write(f, &p) != 0) {
        return -1;
    }
    fputs("</div>\n", f);
    return 0;
}

static int copy_file(FILE *out, const char *path)
{
    char buf[65536];
    size_t got;
    FILE *in = fopen(path, "rb");
    if (in == NULL) {
        return -1;
    }
    while ((got = fread(buf, 1, sizeof buf, in)) > 0) {
        if (fwrite(buf, 1, got, out) != got) {
            fclose(in);
            return -1;
        }
    }
    got = (size_t)ferror(in);
    fclose(in);
    return got ? -1 : 0;
}

static void html_table(FILE *f, int six_only)
{
    size_t i;
    fputs("<table><tr><th>signal</th><th>full scale</th><th>max |error| (% FS)</th><th>at t (s)</th>"
          "<th>RMS (% FS)</th><th>RMS moving (% FS)</th><th>RMS at rest (% FS)</th>"
          "<th>max moving (% FS)</th></tr>\n", f);
    for (i = 0; i < (six_only ? 6u : (size_t)N_SIG); i++) {
        int s = six_only ? fig11[i].sig : (int)i;
        double fs = fs_of(s);
        if (run.truth[s] < 0) {
            continue;
        }
        fprintf(f, "<tr><td>%s</td><td>%.6g %s</td><td>%.4f</td><td>%.3f</td><td>%.4f</td><td>%.4f</td>"
                   "<td>%.4f</td><td>%.4f</td></tr>\n",
                sig_col[s], fs, sig_unit[s], 100.0 * run.all[s].max / fs, run.all[s].at_t_s - run.t0_s,
                100.0 * errstat_rms(&run.all[s]) / fs, 100.0 * errstat_rms(&run.moving[s]) / fs,
                100.0 * errstat_rms(&run.rest[s]) / fs, 100.0 * run.moving[s].max / fs);
    }
    fputs("</table>\n", f);
}

static int write_html(FILE *f, const char *title, const char *rec_path, const char *include, uint64_t n)
{
    static const char *const plant_col = "#8fb3e8", *obs_col = "#c0182a";
    size_t nmax = 2 * run.n_buckets * 2;
    double *xb = malloc(nmax * sizeof *xb), *yb = malloc(nmax * sizeof *yb);
    char t[160], yl[96];
    size_t i;
    int rc = 0;
    if (xb == NULL || yb == NULL) {
        free(xb);
        free(yb);
        return -1;
    }
    fputs("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\">\n<title>", f);
    svg_write_text(f, title);
    fputs("</title>\n<style>\n"
          "body{font-family:Helvetica,Arial,sans-serif;max-width:960px;margin:24px auto;color:#222}\n"
          "table{border-collapse:collapse;margin:8px 0 16px}td,th{border:1px solid #ccc;padding:3px 8px;"
          "text-align:right}th{background:#f3f3f3}td:first-child{text-align:left}\n"
          ".fig{margin:6px 0}h2{margin-top:28px;border-bottom:1px solid #ddd}\n"
          "</style></head><body>\n<h1>", f);
    svg_write_text(f, title);
    fputs("</h1>\n<p>Recording <code>", f);
    svg_write_text(f, strcmp(rec_path, "-") == 0 ? "<stdin>" : rec_path);   /* as rec_open says */
    fprintf(f, "</code>: %llu samples, %.3f s at %.0f Hz. The observer is the fixed-point core "
               "(firmware/) run through the HAL stub; the plant is host_sim/sim/plant.c "
               "(docs/paper.md). Errors are observer minus plant, in %% of each signal's full "
               "scale (the observer's Q31 range).</p>\n",
            (unsigned long long)n, run.t_last_s - run.t0_s, 1.0 / run.ts_s);
    fputs("<h2>Observer vs plant (Fig. 11 signals)</h2>\n", f);
    html_table(f, 1);
    fprintf(f, "<p>Plant: tracks the cycle within %.3f m/s (%.3f mph) at worst (t = %.2f s). "
               "SOC %.3f %% &rarr; %.3f %%: a drop of %.3f points, %.2f %% of the initial value "
               "(paper: about 3.5 %%). Battery %.1f&ndash;%.1f V, %.1f&ndash;%.1f A; "
               "%.4f kWh out, %.4f kWh regenerated.</p>\n",
            run.track_max_mps, run.track_max_mps / MPS_PER_MPH, run.track_at_s - run.t0_s,
            100.0 * run.soc_first, 100.0 * run.soc_last, 100.0 * (run.soc_first - run.soc_last),
            100.0 * (run.soc_first - run.soc_last) / run.soc_first, run.vbat_min, run.vbat_max,
            run.ibat_min, run.ibat_max, run.e_out_j / 3.6e6, run.e_in_j / 3.6e6);

    fputs("<h2>Fig. 9: speed profile</h2>\n", f);
    {
        line_t l[2] = { { TR_VCMD, "cycle v_cmd", "#555555", 2.5, 0 },
                        { TR_VX, "plant vx", obs_col, 1.0, 0 } };
        rc |= plot(f, "Fig. 9  Speed profile (cycle) and the plant's speed", "speed (m/s)", l, 2, xb, yb, 300, 1);
    }
    fputs("<h2>Fig. 10: battery</h2>\n", f);
    {
        line_t soc = { TR_SOC, "SOC", "#1f4e9c", 1.5, 0 }, v = { TR_VBAT, "terminal voltage", "#1f4e9c", 1.2, 0 };
        line_t cur = { TR_IBAT, "current (> 0 discharging)", "#1f4e9c", 1.0, 0 };
        line_t pw = { TR_PBAT, "power (> 0 discharging)", "#1f4e9c", 1.0, 0 };
        rc |= plot(f, "Fig. 10(a)  State of charge", "SOC (%)", &soc, 1, xb, yb, 220, 0);
        rc |= plot(f, "Fig. 10(b)  Battery voltage", "voltage (V)", &v, 1, xb, yb, 220, 0);
        rc |= plot(f, "Fig. 10(c)  Battery current", "current (A)", &cur, 1, xb, yb, 220, 0);
        rc |= plot(f, "Fig. 10(d)  Battery power", "power (kW)", &pw, 1, xb, yb, 220, 0);
    }
    fputs("<h2>Fig. 11: observer (closed forms on the sensed currents and angle) vs plant</h2>\n"
          "<p>Each panel: plant (wide, light) and observer (thin, red) on the same axes, and below "
          "it the observer's error. Lines show the minimum and maximum of each "
          "time bucket, so spikes are kept.</p>\n", f);
    for (i = 0; i < 6; i++) {
        int s = fig11[i].sig;
        line_t l[2] = { { TR_PLANT + (int)i, "plant", plant_col, 3.0, 0 },
                        { TR_OBS + (int)i, "observer", obs_col, 1.0, 0 } };
        line_t e = { TR_ERR + (int)i, "observer - plant", "#333333", 1.0, 0 };
        snprintf(t, sizeof t, "Fig. 11%s  %s", fig11[i].panel, fig11[i].name);
        snprintf(yl, sizeof yl, "%s (%s)", sig_col[s], sig_unit[s]);
        rc |= plot(f, t, yl, l, 2, xb, yb, 280, 1);
        snprintf(t, sizeof t, "Fig. 11%s  error of %s", fig11[i].panel, fig11[i].name);
        snprintf(yl, sizeof yl, "error (%s)", sig_unit[s]);
        rc |= plot(f, t, yl, &e, 1, xb, yb, 180, 0);
    }
    fputs("<h2>Every estimate against the plant</h2>\n", f);
    html_table(f, 0);
    if (run.have_est) {
        int any = 0;
        fputs("<h2>Real drive: mass, grade and brake force against the plant</h2>\n<p>From the "
              "estimates CSV <code>", f);
        svg_write_text(f, run.est.path);
        fputs("</code>, its rows paired with the recording's samples by time. ", f);
        for (i = 0; i < N_DRV; i++) {
            if (run.drv_est[i] < 0 || run.drv_truth[i] < 0) {
                fprintf(f, "No <code>%s</code> in the %s: not plotted. ", drv[i].col,
                        run.drv_est[i] < 0 ? "estimates" : "recording");
            } else {
                any = 1;
            }
        }
        fputs("</p>\n", f);
        if (any) {
            drv_table(f, 1);
        }
        for (i = 0; i < N_DRV; i++) {
            line_t l[2] = { { TR_DRV + 3 * (int)i, "plant", plant_col, 3.0, 0 },
                            { TR_DRV + 3 * (int)i + 1, "estimate", obs_col, 1.0, 0 } };
            line_t e = { TR_DRV + 3 * (int)i + 2, "estimate - plant", "#333333", 1.0, 0 };
            if (run.drv_est[i] < 0 || run.drv_truth[i] < 0) {
                continue;
            }
            snprintf(t, sizeof t, "%s", drv[i].name);
            snprintf(yl, sizeof yl, "%s (%s)", drv[i].col, drv[i].unit);
            rc |= plot(f, t, yl, l, 2, xb, yb, 280, 1);
            snprintf(t, sizeof t, "error of the %s", drv[i].name);
            snprintf(yl, sizeof yl, "error (%s)", drv[i].unit);
            rc |= plot(f, t, yl, &e, 1, xb, yb, 180, 0);
        }
    }
    if (include != NULL) {
        if (copy_file(f, include) != 0) {
            fprintf(stderr, "report: %s: cannot include\n", include);
            rc = -1;
        }
    }
    fputs("</body></html>\n", f);
    free(xb);
    free(yb);
    return rc;
}

int main(int argc, char **argv)
{
    const char *params_path = NULL, *rec_path = NULL, *out_path = NULL, *include = NULL;
    const char *est_path = NULL, *summary_path = NULL;
    const char *title = "EV powertrain observer: the paper's FTP-75 experiment (section 3.3)";
    params_t p;
    params_src_t src;
    obs_calib_t calib;
    outfile_t out;
    char err[ERR_MAX];
    uint64_t n;
    size_t i;
    int rc;

    {
        const cli_opt_t opts[] = {
            { "--params", &params_path },
            { "--rec", &rec_path },
            { "--est", &est_path },
            { "--include", &include },
            { "--out", &out_path },
            { "--title", &title },
            { "--summary", &summary_path },
            { NULL, NULL }
        };
        int args = cli_args("report", usage_text, argc, argv, opts);
        if (args != 0) {
            return args == 1 ? 0 : args;
        }
    }
    if (rec_path == NULL || out_path == NULL) {
        fprintf(stderr, "report: --rec and --out are required\n%s", usage_text);
        return 2;
    }
    if (cli_load_calib(params_path, &p, &src, &calib, &run.fs) != 0) {
        return 2;
    }
    run.rec = rec_open(rec_path, &p, err, sizeof err);
    if (run.rec == NULL) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    for (i = 0; i < N_SIG; i++) {
        run.truth[i] = rec_extra_find(run.rec, sig_col[i]);
    }
    if (run.truth[SIG_vx] < 0) {
        fprintf(stderr, "%s: no truth column %s: not a plant recording\n", rec_path, sig_col[SIG_vx]);
        rec_close(run.rec);
        return 2;
    }
    run.col_vcmd = rec_extra_find(run.rec, "v_cmd_mps");
    run.col_soc = rec_extra_find(run.rec, "soc");
    run.col_vbat = rec_extra_find(run.rec, "vbat_V");
    run.col_ibat = rec_extra_find(run.rec, "ibat_A");
    run.col_flags = rec_extra_find(run.rec, "plant_flags");
    if (est_path != NULL) {
        if (estread_open(&run.est, est_path, err, sizeof err) != 0) {
            fprintf(stderr, "%s\n", err);
            rec_close(run.rec);
            return 2;
        }
        run.have_est = 1;
        for (i = 0; i < N_DRV; i++) {
            run.drv_est[i] = estread_col(&run.est, drv[i].col);
            run.drv_truth[i] = rec_extra_find(run.rec, drv[i].col);
        }
        run.scored = 1;
        for (i = 0; i < SC_N_ALL; i++) {
            run.sc_est[i] = estread_col(&run.est, score_col[i]);
            run.sc_truth[i] = rec_extra_find(run.rec, score_col[i]);
            run.scored &= (run.sc_est[i] >= 0 && run.sc_truth[i] >= 0) || i >= SC_N_COL;
        }
        run.col_slip = rec_extra_find(run.rec, "slip");
        run.sc_flags = estread_col(&run.est, "flags");
        score_init(&run.score, p.vehicle_gravity_m_s2, plant_max_torque_nm(&p));
        (void)atexit(score_release);
        est_advance();
    }
    run.ts_s = 1.0 / rec_rate_hz(run.rec);
    run.bucket_s = rec_frames_hint(run.rec) > 0
                 ? (double)rec_frames_hint(run.rec) * run.ts_s / N_BUCKETS : 0.25;
    run.vbat_min = run.ibat_min = INFINITY;
    run.vbat_max = run.ibat_max = -INFINITY;
    run.progress = isatty(fileno(stderr));

    rc = cli_replay(run.rec, &calib, on_sample, err, sizeof err);
    n = rec_count(run.rec);
    if (run.progress) {
        fputc('\n', stderr);
    }
    rec_close(run.rec);
    if (run.have_est) {
        estread_close(&run.est);
        if (run.est_failed && rc == 0) {
            fprintf(stderr, "%s\n", run.est_err);
            free(run.lo);
            free(run.hi);
            return 2;
        }
    }
    if (rc != 0 || run.oom || n == 0) {
        fprintf(stderr, "%s\n", rc != 0 ? err : run.oom ? "report: out of memory" : "report: empty recording");
        free(run.lo);
        free(run.hi);
        return 2;
    }
    print_table(stdout, n);
    if (outfile_open(&out, out_path, "w", err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        free(run.lo);
        free(run.hi);
        return 2;
    }
    rc = write_html(out.f, title, rec_path, include, n);
    free(run.lo);
    free(run.hi);
    if (rc != 0) {
        outfile_abort(&out, "report: write failed");
        fprintf(stderr, "report: %s: write failed\n", out_path);
        return 1;
    }
    if (outfile_commit(&out, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    if (summary_path == NULL) {
        return 0;
    }
    if (outfile_open(&out, summary_path, "w", err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    write_summary(out.f, title, &p, &src);
    if (outfile_commit(&out, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    return 0;
}
