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

uint16_t rec_vdc_to_cnt(const params_t *p, double vdc_v)
{
    double full = ldexp(1.0, (int)p->sensing_vdc_adc_bits);
    double x = floor(vdc_v * full / p->sensing_vdc_full_scale_v + 0.5);
    if (!(x >= 0.0)) {
        x = 0.0;
    }
    if (x > full - 1.0) {
        x = full - 1.0;
    }
    return (uint16_t)x;
}

int rec_pole_to_cnt(const params_t *p, double v_pole, double vdc_v, uint16_t *cnt)
{
    double x = floor((v_pole / vdc_v + 0.5) * p->sensing_pwm_period_cnt + 0.5);
    if (!(vdc_v > 0.0) || !(x >= 0.0 && x <= p->sensing_pwm_period_cnt)) {
        return -1;
    }
    *cnt = (uint16_t)x;
    return 0;
}

int rec_winding_to_c16(double t_c, int16_t *c16)
{
    if (!(t_c >= WINDING_MIN_C && t_c <= WINDING_MAX_C)) {
        return -1;
    }
    *c16 = (int16_t)floor(t_c / WINDING_LSB_C + 0.5);
    return 0;
}
