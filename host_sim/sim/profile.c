/* The built-in drive profile: the project's own, so `make run` needs no download. About five
 * minutes: city stop-and-go (30 and 50 km/h streets, a slow corner), a highway stretch
 * (on-ramp to 100 km/h, an overtake at 30 m/s, off-ramp), and a last city block.
 *
 * It is a table of segments; a ramp goes to its target speed at a constant |a|. The
 * piecewise-linear speed is sampled at 1 Hz, like the EPA traces, and then interpolated like
 * any cycle. The 1 Hz PCHIP rounds each corner of a ramp, which raises the peak |a| by up to a
 * third over the table's value: urban ramps here are <= 1.4 m/s^2 so that the interpolated
 * profile stays within 2 m/s^2 (checked by tests/test_cycle.c). */
#include "cycle.h"

#include <math.h>
#include <stdlib.h>

typedef enum { SEG_IDLE, SEG_RAMP, SEG_CRUISE } seg_kind_t;

typedef struct {
    seg_kind_t kind;
    double v_mps;    /* RAMP: target speed (accelerate or brake to it) */
    double a_mps2;   /* RAMP: |acceleration| */
    double dur_s;    /* IDLE, CRUISE: duration */
} segment_t;

#define IDLE(d)      { SEG_IDLE, 0.0, 0.0, (d) }
#define RAMP(v, a)   { SEG_RAMP, (v), (a), 0.0 }
#define CRUISE(d)    { SEG_CRUISE, 0.0, 0.0, (d) }

static const segment_t profile[] = {
    /* city: 30 km/h block, stop */
    IDLE(4.0), RAMP(8.3, 1.4), CRUISE(8.0), RAMP(0.0, 1.4), IDLE(6.0),
    /* 50 km/h street, slow corner, stop at a light */
    RAMP(13.9, 1.3), CRUISE(15.0), RAMP(5.6, 1.0), CRUISE(5.0), RAMP(12.5, 1.2), CRUISE(12.0),
    RAMP(0.0, 1.4), IDLE(8.0),
    /* highway: on-ramp to 100 km/h, overtake at 30 m/s, back to 100 km/h, off-ramp */
    RAMP(16.7, 1.4), RAMP(27.8, 0.9), CRUISE(40.0), RAMP(30.0, 0.4), CRUISE(25.0),
    RAMP(27.8, 0.4), CRUISE(20.0), RAMP(13.9, 0.8), CRUISE(10.0), RAMP(0.0, 1.2), IDLE(5.0),
    /* last city block */
    RAMP(11.1, 1.4), CRUISE(10.0), RAMP(0.0, 1.4), IDLE(5.0),
};
#define NSEG (sizeof profile / sizeof profile[0])

int cycle_builtin(cycle_t *c)
{
    double corner_t[NSEG + 1], corner_v[NSEG + 1];
    double *t, *v;
    size_t i, k, n;
    int rc;
    corner_t[0] = 0.0;
    corner_v[0] = 0.0;
    for (i = 0; i < NSEG; i++) {
        const segment_t *s = &profile[i];
        double v0 = corner_v[i];
        corner_v[i + 1] = s->kind == SEG_RAMP ? s->v_mps : v0;   /* IDLE holds 0 as CRUISE holds v */
        corner_t[i + 1] = corner_t[i] + (s->kind == SEG_RAMP ? fabs(s->v_mps - v0) / s->a_mps2
                                                             : s->dur_s);
    }
    n = (size_t)ceil(corner_t[NSEG]) + 1;
    t = malloc(n * sizeof *t);
    v = malloc(n * sizeof *v);
    if (t == NULL || v == NULL) {
        free(t);
        free(v);
        return -1;
    }
    for (k = 0, i = 0; k < n; k++) {
        double tk = (double)k;
        while (i + 1 < NSEG && corner_t[i + 1] <= tk) {
            i++;
        }
        t[k] = tk;
        if (tk >= corner_t[NSEG]) {
            v[k] = corner_v[NSEG];
        } else {
            double f = (tk - corner_t[i]) / (corner_t[i + 1] - corner_t[i]);
            v[k] = corner_v[i] + f * (corner_v[i + 1] - corner_v[i]);
        }
    }
    rc = cycle_from_samples(c, t, v, n, NULL, 0);
    free(t);
    free(v);
    return rc;
}
