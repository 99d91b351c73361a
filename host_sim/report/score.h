/* Issue 9's target metrics of one drive (build/host/estscore; report's summary), accumulated
 * over the estimates rows paired with the plant recording's truth. The definitions (README
 * "Measured", the estimators' table): moving = truth vx > 0.5 m/s; spin or lock = truth
 * |slip| > 0.05; forces in % of the true m g; "after 120 s" counts from the first row;
 * braking = truth Fbrake > 0 (the friction brakes act, moving or holding the car at rest) or
 * estimated Fbrake > 0 (a brake force reported where none acts is an error too). */
#ifndef SCORE_H
#define SCORE_H

#include <stdio.h>

/* The columns both files must have, by name (score_col): recording truth = estimates column. */
enum { SC_VX, SC_FX, SC_FZF, SC_FZR, SC_AX, SC_MASS, SC_GRADE, SC_FB, SC_N_COL };
extern const char *const score_col[SC_N_COL];

typedef struct {
    double max, at_s, sum_sq;   /* at_s: the time of the max, from the first row */
    unsigned long n;
} score_stat_t;

typedef struct {
    double g, t0_s, t_last_s, dist_true_m, dist_est_m, mass_end_pct, fb_peak_n;
    score_stat_t vx, mass, grade, fb, fzf, fzr, fx, ax;
    unsigned long rows;
} score_t;

/* An empty score; g: the params' gravity (forces are scored in % of the true m g). */
void score_init(score_t *s, double g);

/* One estimates row at t_s (rows in time order) with its sample's truth; slip: the truth's
 * slip, NAN if the recording has none. */
void score_row(score_t *s, double t_s, const double truth[SC_N_COL], const double est[SC_N_COL],
               double slip);

/* The metrics, one line each with `indent` before it:
 *     NAME  VALUE UNIT  (target TARGET)  PASS|FAIL|n/a  [at T s: a maximum's time]
 * between a line "estscore: N rows, T s, D m driven" and a last "estscore: N pass, N fail".
 * No rows: nothing printed. Returns the number of FAILs. */
int score_print(FILE *f, const score_t *s, const char *indent);

#endif
