/* sin and cos of an angle given as an unsigned turn fraction (2^32 = one turn, so angles wrap
 * for free; a 16-bit angle a is a << 16). One table, one lookup routine for both values.
 *
 * Method: the table holds sin at the TRIG_STEPS nodes i h of a turn, h = 2 pi / 512, over one
 * and a quarter turns (so cos(i h) is the entry a quarter turn further on: no quadrant logic,
 * no negation). An angle x is taken from its nearest node x0 = i h (i = x / h rounded, the
 * offset d = x - x0 in [-h/2, h/2)) by the first-order Taylor step of both values, which the
 * pair of entries at that one node gives:
 *     sin x = S + C d,   cos x = C - S d,   S = sin x0, C = cos x0.
 * d comes from the 23 bits below the node index, scaled to radians by one product; then each
 * value is one more product and an add. Cost on Cortex-M4: 2 loads, a SMULL, a SMMLA, a SMMLS.
 *
 * Scaling and accuracy: the true values are S cos d + C sin d and C cos d - S sin d, so the
 * step leaves S (1 - cos d) ~ S d^2 / 2, between 0 and h^2/8. The table is sin * (1 - h^2/16),
 * which centres that: |error| <= h^2/16 = 9.41e-6 (0.31 LSB of Q15) everywhere, plus the third
 * order C d^3 / 6 - C d h^2/16 (< 2e-8) and < 3e-9 from the Q30 entries and the truncated
 * products (tests/test_trig.c checks the sum against h^2/16 + 4e-9). The Q30 values lie in
 * [-(1 + 1e-5), 1 + 1e-5] * 2^30. trig_sincos_q15() rounds half up and saturates, so its error
 * is < 0.82 LSB of Q15, and at most the 1 LSB of saturation where the true value is +1. A half
 * turn on negates both values to within 1 LSB of Q30 (the products are truncated: sin adds the
 * floor of its product, cos subtracts the ceiling of its own, as SMMLA and SMMLS do). */
#ifndef TRIG_H
#define TRIG_H

#include <stdint.h>
#include "fixed.h"

#define TRIG_STEPS 512u                                   /* table nodes per turn */
#define TRIG_TABLE_LEN (TRIG_STEPS + (TRIG_STEPS / 4u))   /* [0, 5/4 turn) */
#define TRIG_STEP_RAD_Q32 52707179                        /* h = 2 pi / 512 rad, * 2^32 */

extern const q31_t trig_sin_q30[TRIG_TABLE_LEN];

/* sin and cos of `angle`, Q30 (see the accuracy above). */
static inline void trig_sincos_q30(uint32_t angle, q31_t *s, q31_t *c)
{
    const q31_t *t = &trig_sin_q30[(angle + 0x00400000u) >> 23];   /* the nearest node */
    int32_t d = fx_wrap_diff(angle << 9, 0u);     /* offset from it, 2^-32 of a step */
    int32_t d_rad = fx_hi32((int64_t)d * TRIG_STEP_RAD_Q32);      /* rad * 2^32 */
    q31_t sin0 = t[0];
    q31_t cos0 = t[TRIG_STEPS / 4u];
    *s = fx_mla_hi32(sin0, cos0, d_rad);   /* sin0 + floor(cos0 d_rad / 2^32) */
    *c = fx_mls_hi32(cos0, sin0, d_rad);   /* cos0 - ceil(sin0 d_rad / 2^32) */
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
