/* Issue 9's target metrics (score.h). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "diag.h"
#include "score.h"

#define MOVING_MPS 0.5
#define SPIN_SLIP 0.05
#define SETTLE_S 120.0
#define DEG_PER_RAD 57.295779513082320876798
#define TM_SHARE 0.3      /* Tm's median: rows above this share of the maximum torque */
#define MAGNET_SETTLE_S 60.0
#define MAGNET_SPEED 0.3  /* the magnet: rows above this share of the top speed */

const char *const score_col[SC_N_ALL] = {
    "vx_mps", "Fx_N", "Fzf_N", "Fzr_N", "ax_mps2", "mass_kg", "grade_rad", "Fbrake_N",
    "Tm_Nm", "magnet_C"
};

/* Append v (the buffer doubles; out of memory: the value is dropped, and counted nowhere). */
static void buf_add(score_buf_t *b, double v)
{
    if (b->n == b->cap) {
        size_t cap = b->cap > 0 ? 2u * b->cap : 1024u;
        double *nv = realloc(b->v, cap * sizeof *nv);
        if (nv == NULL) {
            return;
        }
        b->v = nv;
        b->cap = cap;
    }
    b->v[b->n++] = v;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The median of the buffer's values (sorts them); 0 if empty. */
static double buf_median(score_buf_t *b)
{
    if (b->n == 0) {
        return 0.0;
    }
    qsort(b->v, b->n, sizeof b->v[0], cmp_double);
    return b->n % 2 ? b->v[b->n / 2] : 0.5 * (b->v[b->n / 2 - 1] + b->v[b->n / 2]);
}

static void stat_add(score_stat_t *st, double e, double t_s)
{
    if (fabs(e) > st->max || st->n == 0) {
        st->max = fabs(e);
        st->at_s = t_s;
    }
    st->sum_sq += e * e;
    st->n++;
}

static double stat_rms(const score_stat_t *st)
{
    return st->n > 0 ? sqrt(st->sum_sq / (double)st->n) : 0.0;
}

void score_init(score_t *s, double g, double tmax_nm)
{
    static const score_t zero;
    *s = zero;
    s->g = g;
    s->tmax_nm = tmax_nm;
}

void score_free(score_t *s)
{
    free(s->tm_rel.v);
    free(s->magnet.v);
    memset(&s->tm_rel, 0, sizeof s->tm_rel);
    memset(&s->magnet, 0, sizeof s->magnet);
}

/* Tm and the magnet's temperature, where both files have them. */
static void score_motor(score_t *s, double t, const double truth[SC_N_ALL],
                        const double est[SC_N_ALL])
{
    if (s->tmax_nm > 0.0 && !isnan(truth[SC_TM]) && !isnan(est[SC_TM])) {
        if (fabs(truth[SC_TM]) > TM_SHARE * s->tmax_nm) {
            buf_add(&s->tm_rel, 100.0 * (est[SC_TM] - truth[SC_TM]) / truth[SC_TM]);
        }
        if (truth[SC_VX] > MOVING_MPS) {
            stat_add(&s->tm, 100.0 * (est[SC_TM] - truth[SC_TM]) / s->tmax_nm, t);
        }
    }
    if (t >= MAGNET_SETTLE_S && !isnan(truth[SC_MAGNET]) && !isnan(est[SC_MAGNET])) {
        buf_add(&s->magnet, truth[SC_VX]);
        buf_add(&s->magnet, est[SC_MAGNET] - truth[SC_MAGNET]);
    }
}

/* The magnet's RMS error over its rows above MAGNET_SPEED of the top speed; n: their number. */
static double magnet_rms(const score_t *s, unsigned long *n)
{
    double sum = 0.0;
    size_t i;
    *n = 0;
    for (i = 0; i + 1 < s->magnet.n; i += 2) {
        if (s->magnet.v[i] > MAGNET_SPEED * s->vx_top) {
            sum += s->magnet.v[i + 1] * s->magnet.v[i + 1];
            (*n)++;
        }
    }
    return *n > 0 ? sqrt(sum / (double)*n) : 0.0;
}

void score_row(score_t *s, double t_s, const double truth[SC_N_ALL], const double est[SC_N_ALL],
               double slip, double flags)
{
    double t, mg = truth[SC_MASS] * s->g;
    if (s->rows == 0) {
        s->t0_s = s->t_last_s = t_s;
    }
    s->rows++;
    t = t_s - s->t0_s;
    /* distance: both speeds integrated over the same rows */
    s->dist_true_m += truth[SC_VX] * (t_s - s->t_last_s);
    s->dist_est_m += est[SC_VX] * (t_s - s->t_last_s);
    s->t_last_s = t_s;
    if (flags >= 0.0 && flags < 4294967296.0 && (((uint32_t)flags) & OBS_ST_INVALID) != 0u) {
        if (s->invalid == 0) {
            s->invalid_at_s = t;
        }
        s->invalid++;
    }
    s->vx_top = fmax(s->vx_top, truth[SC_VX]);
    score_motor(s, t, truth, est);
    s->mass_end_pct = 100.0 * (est[SC_MASS] - truth[SC_MASS]) / truth[SC_MASS];
    if (!(fabs(slip) > SPIN_SLIP)) {
        stat_add(&s->vx, est[SC_VX] - truth[SC_VX], t);
    }
    if (truth[SC_FB] > 0.0 || est[SC_FB] > 0.0) {
        stat_add(&s->fb, est[SC_FB] - truth[SC_FB], t);
        s->fb_peak_n = fmax(s->fb_peak_n, truth[SC_FB]);
    }
    if (truth[SC_VX] <= MOVING_MPS) {
        return;
    }
    stat_add(&s->fzf, 100.0 * (est[SC_FZF] - truth[SC_FZF]) / mg, t);
    stat_add(&s->fzr, 100.0 * (est[SC_FZR] - truth[SC_FZR]) / mg, t);
    stat_add(&s->fx, 100.0 * (est[SC_FX] - truth[SC_FX]) / mg, t);
    stat_add(&s->ax, est[SC_AX] - truth[SC_AX], t);
    if (t >= SETTLE_S) {
        stat_add(&s->mass, s->mass_end_pct, t);
        stat_add(&s->grade, DEG_PER_RAD * (est[SC_GRADE] - truth[SC_GRADE]), t);
    }
}

/* Where the lines go, and the verdicts so far. */
typedef struct {
    FILE *f;
    const char *indent;
    int pass, fail;
} tally_t;

/* One metric line; n = 0: no row qualified (n/a, neither pass nor fail); at_s >= 0: a maximum,
 * at that time. */
static void verdict(tally_t *o, const char *name, double v, const char *unit, double target,
                    unsigned long n, double at_s)
{
    const char *res = n == 0 ? "n/a" : fabs(v) <= target ? "PASS" : "FAIL";
    char at[32] = "";
    if (n > 0) {
        o->pass += fabs(v) <= target;
        o->fail += fabs(v) > target;
    }
    if (n > 0 && at_s >= 0.0) {
        snprintf(at, sizeof at, "  at %.2f s", at_s);
    }
    fprintf(o->f, "%s%-26s %10.4f %-6s (target %g)  %s%s\n", o->indent, name, n > 0 ? v : 0.0,
            unit, target, res, at);
}

int score_print(FILE *f, score_t *s, const char *indent)
{
    tally_t o = { NULL, NULL, 0, 0 };
    double dt = s->dist_true_m;
    unsigned long n_mag;
    double mag = magnet_rms(s, &n_mag);
    if (s->rows == 0) {
        return 0;
    }
    o.f = f;
    o.indent = indent;
    fprintf(f, "%sestscore: %lu rows, %.1f s, %.0f m driven\n", indent, s->rows,
            s->t_last_s - s->t0_s, dt);
    verdict(&o, "vx_max_err", s->vx.max, "m/s", 0.15, s->vx.n, s->vx.at_s);
    verdict(&o, "distance_err", dt > 0.0 ? 100.0 * (s->dist_est_m - dt) / dt : 0.0, "%", 0.3,
            dt > 0.0, -1.0);
    verdict(&o, "mass_max_err_after_120s", s->mass.max, "%", 3.0, s->mass.n, s->mass.at_s);
    verdict(&o, "mass_err_end", s->mass_end_pct, "%", 1.5, s->rows, -1.0);
    verdict(&o, "grade_rms_after_120s", stat_rms(&s->grade), "deg", 0.3, s->grade.n, -1.0);
    verdict(&o, "fbrake_rms_of_peak",
            s->fb_peak_n > 0.0 ? 100.0 * stat_rms(&s->fb) / s->fb_peak_n : 0.0, "%", 8.0,
            s->fb.n, -1.0);
    verdict(&o, "fzf_max_err", s->fzf.max, "% mg", 1.5, s->fzf.n, s->fzf.at_s);
    verdict(&o, "fzf_rms_err", stat_rms(&s->fzf), "% mg", 0.5, s->fzf.n, -1.0);
    verdict(&o, "fzr_max_err", s->fzr.max, "% mg", 1.5, s->fzr.n, s->fzr.at_s);
    verdict(&o, "fzr_rms_err", stat_rms(&s->fzr), "% mg", 0.5, s->fzr.n, -1.0);
    verdict(&o, "fx_rms_err", stat_rms(&s->fx), "% mg", 1.0, s->fx.n, -1.0);
    verdict(&o, "ax_rms_err", stat_rms(&s->ax), "m/s^2", 0.05, s->ax.n, -1.0);
    verdict(&o, "tm_median_err_above_30pct", buf_median(&s->tm_rel), "%", 1.0, s->tm_rel.n, -1.0);
    verdict(&o, "tm_rms_err_of_max", stat_rms(&s->tm), "%", 1.0, s->tm.n, -1.0);
    verdict(&o, "magnet_rms_after_60s", mag, "K", 8.0, n_mag, -1.0);
    verdict(&o, "invalid_rows", 100.0 * (double)s->invalid / (double)s->rows, "%", 0.0,
            s->rows, s->invalid > 0 ? s->invalid_at_s : -1.0);
    fprintf(f, "%sestscore: %d pass, %d fail\n", indent, o.pass, o.fail);
    return o.fail;
}
