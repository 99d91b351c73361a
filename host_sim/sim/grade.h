/* A road grade profile file for the plant (README "Grade profile"): a CSV with the header
 * `distance_m,grade_pct` and one row per point, distances strictly increasing, grades in
 * -100 .. 100 %. Lines starting with '#' and blank lines are skipped. */
#ifndef GRADE_H
#define GRADE_H

#include <stddef.h>

typedef struct {
    size_t n;
    double *x_m;       /* distance along the road */
    double *pct;       /* grade, % (100 tan of the road angle) */
} grade_t;

/* Read `path`. 0, or -1 with err = "FILE:LINE: field: why" (LINE 0: cannot open, no rows);
 * on error `g` is left empty. */
int grade_load(const char *path, grade_t *g, char *err, size_t errlen);
void grade_free(grade_t *g);

#endif
