/* Issue 9's target metrics of one drive (build/host/estscore; report's summary), accumulated
 * over the estimates rows paired with the plant recording's truth. The definitions (README
 * "Measured", the estimators' table): moving = truth vx > 0.5 m/s; spin or lock = truth
 * |slip| > 0.05; forces in % of the true m g; "after 120 s" counts from the first row;
 * braking = truth Fbrake > 0 (the friction brakes act, moving or holding the car at rest) or
 * estimated Fbrake > 0 (a brake force reported where none acts is an error too). */
#ifndef SCORE_H
#define SCORE_H

#include <stdio.h>

/* The columns by name (score_col): recording truth = estimates column. Both files must have the
 * first SC_N_COL; the others are optional (a value NAN where either file has none: their
 * metrics are n/a): the motor torque, and the magnet's temperature (issue 22). */
enum { SC_VX, SC_FX, SC_FZF, SC_FZR, SC_AX, SC_MASS, SC_GRADE, SC_FB, SC_N_COL,
       SC_TM = SC_N_COL, SC_MAGNET, SC_N_ALL };
extern const char *const score_col[SC_N_ALL];

typedef struct {
    double max, at_s, sum_sq;   /* at_s: the time of the max, from the first row */
    unsigned long n;
} score_stat_t;

/* Values kept for a median, or for a threshold known only at the end (the top speed). */
typedef struct {
    double *v;
    size_t n, cap;
} score_buf_t;

typedef struct {
    double g, t0_s, t_last_s, dist_true_m, dist_est_m, mass_end_pct, fb_peak_n;
    double tmax_nm, vx_top;     /* the motor's maximum torque; the top truth vx so far */
    score_stat_t vx, mass, grade, fb, fzf, fzr, fx, ax, tm;
    score_buf_t tm_rel;         /* Tm's relative errors above 30 % of tmax, % */
    score_buf_t magnet;         /* after the first minute: truth vx and error (K) pairs */
    unsigned long rows, invalid;   /* rows; those whose estimates say they are invalid */
    double invalid_at_s;        /* the first of those, from the first row */
} score_t;

/* An empty score; g: the params' gravity (forces are scored in % of the true m g); tmax_nm the
 * motor's maximum torque (Tm is scored in % of it; not > 0: Tm n/a). score_free releases
 * what the rows kept. */
void score_init(score_t *s, double g, double tmax_nm);
void score_free(score_t *s);

/* One estimates row at t_s (rows in time order) with its sample's truth; slip: the truth's
 * slip, NAN if the recording has none; flags: the row's status word, NAN if the estimates have
 * none; the optional columns NAN where absent. */
void score_row(score_t *s, double t_s, const double truth[SC_N_ALL], const double est[SC_N_ALL],
               double slip, double flags);

/* The metrics, one line each with `indent` before it (Tm: the median relative error where
 * |truth Tm| > 30 % of tmax, and the RMS error in % of tmax while moving; the magnet: the RMS
 * error after the first minute where truth vx > 30 % of the drive's top speed; the share of
 * rows whose status word has OBS_ST_INVALID, target 0: the plant injects no fault, so each is
 * a false alarm, and the estimates of such rows are not to be used):
 *     NAME  VALUE UNIT  (target TARGET)  PASS|FAIL|n/a  [at T s: a maximum's time]
 * between a line "estscore: N rows, T s, D m driven" and a last "estscore: N pass, N fail".
 * No rows: nothing printed. Returns the number of FAILs. */
int score_print(FILE *f, score_t *s, const char *indent);

#endif
