/* estscore: issue 9's target metrics for one drive, from a plant recording (its truth columns)
 * and the estimates CSV that replay wrote from it (any --every: the recording is read in step
 * and only the samples that have an estimates row count). Prints one line per metric:
 *
 *     NAME  VALUE UNIT  (target TARGET)  PASS|FAIL|n/a  [at T s: a maximum's time]
 *
 * and a last line "estscore: N pass, N fail". The definitions (README "Measured", the
 * estimators' table): moving = truth vx > 0.5 m/s; spin or lock = truth |slip| > 0.05; forces in
 * % of the true m g; "after 120 s" counts from the first sample; braking = truth Fbrake > 0 (the
 * friction brakes act, moving or holding the car at rest) or estimated Fbrake > 0 (a brake force
 * reported where none acts is an error too).
 * The exit status is 0 whatever the verdicts (it measures), 2 on bad input. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "estread.h"
#include "params.h"
#include "recording.h"

#define ERR_MAX (REC_ERR_MAX + 256)
#define MOVING_MPS 0.5
#define SPIN_SLIP 0.05
#define SETTLE_S 120.0
#define DEG_PER_RAD 57.295779513082320876798

static const char usage_text[] =
    "usage: estscore [--params FILE] --rec REC --est EST.csv\n"
    "  --rec REC      a plant recording (plant --out), CSV or binary (- = stdin)\n"
    "  --est EST.csv  the estimates replay wrote from REC (any --every)\n"
    "  --params FILE  the params REC was recorded with (the sensing chain; default: defaults)\n"
    "Prints each of issue 9's target metrics with PASS/FAIL against its target.\n";

/* The columns both files must have, by name: recording truth = estimates column. */
enum { C_VX, C_FX, C_FZF, C_FZR, C_AX, C_MASS, C_GRADE, C_FB, N_COL };
static const char *const col_name[N_COL] = {
    "vx_mps", "Fx_N", "Fzf_N", "Fzr_N", "ax_mps2", "mass_kg", "grade_rad", "Fbrake_N"
};

typedef struct {
    double max, at_s, sum_sq;   /* at_s: the time of the max, from the first sample */
    unsigned long n;
} stat_t;

static double t_now_s;   /* the row's time, from the first sample */

static void stat_add(stat_t *s, double e)
{
    if (fabs(e) > s->max || s->n == 0) {
        s->max = fabs(e);
        s->at_s = t_now_s;
    }
    s->sum_sq += e * e;
    s->n++;
}

static double stat_rms(const stat_t *s)
{
    return s->n > 0 ? sqrt(s->sum_sq / (double)s->n) : 0.0;
}

static int n_pass, n_fail;

/* One metric line; n = 0: no sample qualified (n/a, neither pass nor fail); at_s >= 0: a
 * maximum, at that time. */
static void verdict(const char *name, double v, const char *unit, double target, unsigned long n,
                    double at_s)
{
    const char *res = n == 0 ? "n/a" : fabs(v) <= target ? "PASS" : "FAIL";
    char at[32] = "";
    if (n > 0) {
        n_pass += fabs(v) <= target;
        n_fail += fabs(v) > target;
    }
    if (n > 0 && at_s >= 0.0) {
        snprintf(at, sizeof at, "  at %.2f s", at_s);
    }
    printf("%-26s %10.4f %-6s (target %g)  %s%s\n", name, n > 0 ? v : 0.0, unit, target, res, at);
}

int main(int argc, char **argv)
{
    const char *params_path = NULL, *rec_path = NULL, *est_path = NULL;
    params_t p;
    params_src_t src;
    rec_reader_t *rec;
    estread_t est;
    char err[ERR_MAX];
    int truth[N_COL], ecol[N_COL], slip_col, i, rc = 0;
    double ts_s, t0_s = 0.0, t_prev = 0.0, g, dist_true = 0.0, dist_est = 0.0;
    double mass_end = 0.0, fb_peak = 0.0;
    stat_t vx = { 0 }, mass = { 0 }, grade = { 0 }, fb = { 0 }, fzf = { 0 }, fzr = { 0 };
    stat_t fx = { 0 }, ax = { 0 };
    unsigned long rows = 0;

    {
        const cli_opt_t opts[] = {
            { "--params", &params_path },
            { "--rec", &rec_path },
            { "--est", &est_path },
            { NULL, NULL }
        };
        int args = cli_args("estscore", usage_text, argc, argv, opts);
        if (args != 0) {
            return args == 1 ? 0 : args;
        }
    }
    if (rec_path == NULL || est_path == NULL) {
        fprintf(stderr, "estscore: --rec and --est are required\n%s", usage_text);
        return 2;
    }
    if (cli_load_params(params_path, &p, &src) != 0) {
        return 2;
    }
    g = p.vehicle_gravity_m_s2;
    rec = rec_open(rec_path, &p, err, sizeof err);
    if (rec == NULL) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    if (estread_open(&est, est_path, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        rec_close(rec);
        return 2;
    }
    for (i = 0; i < N_COL; i++) {
        truth[i] = rec_extra_find(rec, col_name[i]);
        ecol[i] = estread_col(&est, col_name[i]);
        if (truth[i] < 0 || ecol[i] < 0) {
            fprintf(stderr, "%s: no column %s: not a plant recording and its estimates\n",
                    truth[i] < 0 ? rec_path : est_path, col_name[i]);
            rc = 2;
        }
    }
    if (estread_col(&est, "t_s") != 0) {
        fprintf(stderr, "%s:1: t_s: the first column must be t_s\n", est_path);
        rc = 2;
    }
    slip_col = rec_extra_find(rec, "slip");
    ts_s = 1.0 / rec_rate_hz(rec);

    while (rc == 0) {
        double t_rec, t_est, tv[N_COL], ev[N_COL], mg;
        obs_sample_t s;
        int r = estread_next(&est, err, sizeof err);
        if (r <= 0) {
            rc = r < 0 ? 2 : 0;
            break;
        }
        t_est = est.val[0];
        /* the recording's sample of this row (rows may skip samples, never go back) */
        do {
            r = rec_read(rec, &t_rec, &s);
        } while (r == 1 && t_rec < t_est - 0.5 * ts_s);
        if (r <= 0 || t_rec > t_est + 0.5 * ts_s) {
            if (r < 0) {
                snprintf(err, sizeof err, "%s", rec_error(rec));
            } else {
                snprintf(err, sizeof err, "%s:%lu: t_s: %.9g has no sample in %s", est_path,
                         est.line, t_est, rec_path);
            }
            rc = 2;
            break;
        }
        for (i = 0; i < N_COL; i++) {
            tv[i] = rec_extra_value(rec, (size_t)truth[i]);
            ev[i] = est.val[ecol[i]];
        }
        if (rows == 0) {
            t0_s = t_prev = t_rec;
        }
        rows++;
        t_now_s = t_rec - t0_s;
        /* distance: both speeds integrated over the same rows */
        dist_true += tv[C_VX] * (t_rec - t_prev);
        dist_est += ev[C_VX] * (t_rec - t_prev);
        t_prev = t_rec;
        mg = tv[C_MASS] * g;
        mass_end = 100.0 * (ev[C_MASS] - tv[C_MASS]) / tv[C_MASS];
        if (slip_col < 0 || fabs(rec_extra_value(rec, (size_t)slip_col)) <= SPIN_SLIP) {
            stat_add(&vx, ev[C_VX] - tv[C_VX]);
        }
        if (tv[C_FB] > 0.0 || ev[C_FB] > 0.0) {
            stat_add(&fb, ev[C_FB] - tv[C_FB]);
            fb_peak = fmax(fb_peak, tv[C_FB]);
        }
        if (tv[C_VX] <= MOVING_MPS) {
            continue;
        }
        stat_add(&fzf, 100.0 * (ev[C_FZF] - tv[C_FZF]) / mg);
        stat_add(&fzr, 100.0 * (ev[C_FZR] - tv[C_FZR]) / mg);
        stat_add(&fx, 100.0 * (ev[C_FX] - tv[C_FX]) / mg);
        stat_add(&ax, ev[C_AX] - tv[C_AX]);
        if (t_rec - t0_s >= SETTLE_S) {
            stat_add(&mass, mass_end);
            stat_add(&grade, DEG_PER_RAD * (ev[C_GRADE] - tv[C_GRADE]));
        }
    }
    estread_close(&est);
    rec_close(rec);
    if (rc != 0) {
        fprintf(stderr, "%s\n", err);
        return rc;
    }
    if (rows == 0) {
        fprintf(stderr, "%s: no rows\n", est_path);
        return 2;
    }
    printf("estscore: %lu rows, %.1f s, %.0f m driven\n", rows, t_prev - t0_s, dist_true);
    verdict("vx_max_err", vx.max, "m/s", 0.15, vx.n, vx.at_s);
    verdict("distance_err", dist_true > 0.0 ? 100.0 * (dist_est - dist_true) / dist_true : 0.0,
            "%", 0.3, dist_true > 0.0, -1.0);
    verdict("mass_max_err_after_120s", mass.max, "%", 3.0, mass.n, mass.at_s);
    verdict("mass_err_end", mass_end, "%", 1.5, rows, -1.0);
    verdict("grade_rms_after_120s", stat_rms(&grade), "deg", 0.3, grade.n, -1.0);
    verdict("fbrake_rms_of_peak", fb_peak > 0.0 ? 100.0 * stat_rms(&fb) / fb_peak : 0.0, "%", 8.0,
            fb.n, -1.0);
    verdict("fzf_max_err", fzf.max, "% mg", 1.5, fzf.n, fzf.at_s);
    verdict("fzf_rms_err", stat_rms(&fzf), "% mg", 0.5, fzf.n, -1.0);
    verdict("fzr_max_err", fzr.max, "% mg", 1.5, fzr.n, fzr.at_s);
    verdict("fzr_rms_err", stat_rms(&fzr), "% mg", 0.5, fzr.n, -1.0);
    verdict("fx_rms_err", stat_rms(&fx), "% mg", 1.0, fx.n, -1.0);
    verdict("ax_rms_err", stat_rms(&ax), "m/s^2", 0.05, ax.n, -1.0);
    printf("estscore: %d pass, %d fail\n", n_pass, n_fail);
    return 0;
}
