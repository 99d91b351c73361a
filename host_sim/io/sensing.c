/* The sensing chain's converters (sensing.h). */
#include "sensing.h"
#include "rec_format.h"

#include <math.h>

uint16_t rec_current_to_cnt(const params_t *p, double i_a)
{
    double half = ldexp(1.0, (int)p->sensing_adc_bits - 1);
    double top = 2.0 * half - 1.0;
    /* i * 2^(b-1) is exact, so the count is one correctly rounded division away from i. */
    double x = floor(i_a * half / p->sensing_current_full_scale_a + half + 0.5);
    if (!(x >= 0.0)) {
        x = 0.0;
    }
    if (x > top) {
        x = top;
    }
    return (uint16_t)x;
}

uint16_t rec_angle_to_cnt(const params_t *p, double theta_m_rad)
{
    double turn = ldexp(1.0, (int)p->sensing_angle_bits);
    double n = floor(theta_m_rad * turn / (TWO_PI));
    n -= turn * floor(n / turn);
    if (!(n >= 0.0) || n >= turn) {   /* only for non-finite or absurdly large angles */
        n = 0.0;
    }
    return (uint16_t)n;
}
