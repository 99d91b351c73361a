/* Drive cycles: a vehicle speed trace (time, speed) read from a file or built in, and its
 * evaluation at any time by a smooth interpolation.
 *
 * Formats (cycle_load):
 *   - CSV: first line `time_s,speed_mps`, then `seconds,metres_per_second` rows
 *     (the uniform files of ../shared/cycles).
 *   - EPA text (`*col.txt`): up to two header lines (the EPA files have one or two), then
 *     `seconds mph` rows separated by tabs or spaces; CRLF and a missing final newline are fine.
 *   A name ending in ".csv" is CSV; any other name (or "-" = stdin) is CSV when its first line
 *   starts with "time_s," and EPA text otherwise. Blank lines are skipped. Times must be strictly
 *   increasing (any spacing), speeds finite and >= 0, at least two rows.
 *
 * Interpolation: monotone piecewise cubic Hermite (PCHIP, Fritsch-Carlson with the
 * Fritsch-Butland weighted harmonic-mean slopes, as in Matlab pchip / SciPy PchipInterpolator).
 * Why: the 1 Hz traces are speed samples, and the model needs an acceleration. Linear
 * interpolation gives a step acceleration (and an infinite jerk at every sample); a natural
 * cubic spline overshoots below zero next to every stop. PCHIP passes through every sample,
 * stays between neighbouring samples (so never below zero, and exactly 0 between two zero
 * samples: a stopped car stays stopped), and is C1: the acceleration dv/dt is continuous
 * (piecewise quadratic), the jerk is not. Outside [t first, t last] the speed is held at the end
 * value and the acceleration is 0.
 *
 * Memory: the arrays grow with realloc while reading; no fixed limit. */
#ifndef CYCLE_H
#define CYCLE_H

#include <stddef.h>
#include <stdio.h>

typedef struct {
    size_t n;            /* number of samples, >= 2 */
    double *t_s;         /* sample times, strictly increasing */
    double *v_mps;       /* sample speeds, >= 0 */
    double *slope_mps2;  /* interpolant's dv/dt at each sample (PCHIP slopes) */
    double *dist_m;      /* distance travelled from t_s[0] to each sample (exact integral) */
} cycle_t;

typedef enum { CYCLE_AUTO, CYCLE_CSV, CYCLE_EPA_TXT } cycle_format_t;

/* Read `path` ("-" = stdin). Returns 0, or -1 with err = "FILE:LINE: field: why" (LINE 0 for
 * a file-level problem: cannot open, no samples). `c` needs no init; on error it is left empty. */
int cycle_load(const char *path, cycle_t *c, char *err, size_t errlen);

/* Same from an open stream; `name` is used in messages and for CYCLE_AUTO. */
int cycle_read(FILE *f, const char *name, cycle_format_t fmt, cycle_t *c, char *err, size_t errlen);

/* From arrays (copied): the same checks, errors as "sample K: field: why" (K from 0). */
int cycle_from_samples(cycle_t *c, const double *t_s, const double *v_mps, size_t n, char *err,
                       size_t errlen);

/* The project's built-in drive profile (profile.c): about 5 minutes of urban stop-and-go with a
 * highway stretch, made in memory, 1 Hz. Returns 0, or -1 if out of memory. */
int cycle_builtin(cycle_t *c);

void cycle_free(cycle_t *c);

double cycle_start_s(const cycle_t *c);
double cycle_end_s(const cycle_t *c);

/* Speed and acceleration at time t (either pointer may be NULL). */
void cycle_eval(const cycle_t *c, double t_s, double *v_mps, double *a_mps2);

/* Distance travelled from the first sample to time t: the exact integral of the interpolant,
 * so the rotor angle made from it does not drift with the step size. */
double cycle_distance_m(const cycle_t *c, double t_s);

#endif
