/* sin and cos of an angle given as an unsigned turn fraction (2^32 = one turn, so angles wrap
 * for free; a 16-bit angle a is a << 16). One table, one lookup routine for both values.
 *
 * Method: sin over [0, 3/4 turn] in TRIG_TABLE_LEN Q30 entries, step h = pi/256. For an angle
 * in the first half turn, sin is interpolated at the angle and cos a quarter turn further
 * along, at the same interval index + 128, with the same fraction (one address, two pairs of
 * loads); in the second half turn both are negated (sin(x + pi) = -sin x). No quadrant logic.
 *
 * Scaling and accuracy: the table is sin * (1 + h^2/16), which centres the chord error of the
 * linear interpolation: |error| <= h^2/16 = 9.4e-6 (0.31 LSB of Q15) everywhere; the Q30
 * entries and the truncated interpolation add < 3e-9. The Q30 values lie in
 * [-(1 + 1e-5), 1 + 1e-5] * 2^30. trig_sincos_q15() rounds half up and saturates, so its error
 * is < 0.82 LSB of Q15, and at most the 1 LSB of saturation where the true value is +1.
 * Only the top 32 - 9 = 23 bits below the half-turn bit are used (index 8, fraction 23). */
#ifndef TRIG_H
#define TRIG_H

#include <stdint.h>
#include "fixed.h"

#define TRIG_HALF_STEPS 256u                                  /* table steps per half turn */
#define TRIG_TABLE_LEN (((TRIG_HALF_STEPS * 3u) / 2u) + 1u)   /* [0, 3/4 turn], both ends */

extern const q31_t trig_sin_q30[TRIG_TABLE_LEN];

/* Linear interpolation in the table from entry t[0] to t[1], frac in [0, 1) as 0.31. */
static inline q31_t trig_interp(const q31_t *t, int32_t frac)
{
    int32_t rise = t[1] - t[0];
    return t[0] + (2 * fx_hi32((int64_t)rise * frac));
}

/* sin and cos of `angle`, Q30 (see the accuracy above). */
static inline void trig_sincos_q30(uint32_t angle, q31_t *s, q31_t *c)
{
    const q31_t *t = &trig_sin_q30[(angle << 1) >> 24];       /* interval in the half turn */
    int32_t frac = fx_opaque((int32_t)((angle << 9) >> 1));   /* 23 bits below it, 0.31 */
    int32_t neg = fx_sign_mask(fx_wrap_diff(angle, 0u));      /* second half turn: -1 */
    *s = fx_negate_if(trig_interp(t, frac), neg);
    *c = fx_negate_if(trig_interp(&t[TRIG_HALF_STEPS / 2u], frac), neg);
}

/* sin and cos of `angle`, Q15: rounded half up and saturated. */
static inline void trig_sincos_q15(uint32_t angle, q15_t *s, q15_t *c)
{
    q31_t s30, c30;
    trig_sincos_q30(angle, &s30, &c30);
    *s = q15_sat(fx_rshr32(s30, 15u));
    *c = q15_sat(fx_rshr32(c30, 15u));
}

/* sin and cos of `angle`, Q31, saturated symmetrically at +-Q31_MAX (so never Q31_MIN). */
static inline q31_t trig_q30_to_q31(q31_t v)
{
    return (v >= 0x40000000) ? Q31_MAX : ((v <= -0x40000000) ? -Q31_MAX : (v * 2));
}
static inline void trig_sincos_q31(uint32_t angle, q31_t *s, q31_t *c)
{
    q31_t s30, c30;
    trig_sincos_q30(angle, &s30, &c30);
    *s = trig_q30_to_q31(s30);
    *c = trig_q30_to_q31(c30);
}

#endif
