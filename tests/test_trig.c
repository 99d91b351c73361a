/* firmware/trig.h against double sin/cos: exhaustively over all 65536 16-bit angles, and over
 * a fixed sample of 32-bit angles. The tolerances are the bounds derived in trig.h. */
#include "check.h"
#include "trig.h"

#include <math.h>
#include <stdlib.h>
#include <stdint.h>

#define TWO_PI 6.283185307179586
#define H_STEP (TWO_PI / TRIG_STEPS)
/* trig.h: the first-order step from the nearest node errs by <= h^2/16, plus third-order
 * terms below 2e-8 and < 3e-9 from the Q30 entries and the truncated products; the sum is
 * checked against h^2/16 + 4e-9 (the third-order terms peak where the second-order one does
 * not). */
#define Q30_TOL (H_STEP * H_STEP / 16.0 + 4e-9)

static double turn_rad(uint32_t a) { return (double)a / 4294967296.0 * TWO_PI; }

/* Every table entry is the documented formula, recomputed here; and the table covers a turn
 * and a quarter, so that the cosine of every node is an entry. */
TEST(trig_table_is_scaled_sine)
{
    unsigned i;
    CHECK_EQ_INT(TRIG_TABLE_LEN, TRIG_STEPS + TRIG_STEPS / 4u);
    CHECK_NEAR(TRIG_STEP_RAD_Q32, H_STEP * 4294967296.0, 0.5);
    for (i = 0; i < TRIG_TABLE_LEN; i++) {
        double want = sin(i * H_STEP) * (1.0 - H_STEP * H_STEP / 16.0) * 1073741824.0;
        CHECK_NEAR(trig_sin_q30[i], want, 0.5);
    }
}

/* The target: at most 1 LSB of Q15 over all 65536 angles. Below the saturation at
 * +-1 the bound is tighter: 0.5 (rounding) + 0.31 (interpolation) + 1e-4. */
TEST(trig_q15_exhaustive_within_one_lsb)
{
    uint32_t a;
    double worst = 0.0, worst_unsat = 0.0;
    for (a = 0; a < 65536u; a++) {
        q15_t s, c;
        double x = turn_rad(a << 16), es, ec;
        trig_sincos_q15(a << 16, &s, &c);
        es = fabs(s - sin(x) * 32768.0);
        ec = fabs(c - cos(x) * 32768.0);
        worst = fmax(worst, fmax(es, ec));
        if (fabs(sin(x)) * 32768.0 <= 32767.0) {
            worst_unsat = fmax(worst_unsat, es);
        }
        if (fabs(cos(x)) * 32768.0 <= 32767.0) {
            worst_unsat = fmax(worst_unsat, ec);
        }
    }
    CHECK(worst <= 1.0);
    CHECK(worst_unsat <= 0.82);
    printf("note: trig Q15 max error %.3f LSB (%.3f LSB away from +-1)\n", worst, worst_unsat);
}

/* The Q30 values the Park transform uses, over all 16-bit angles at four sub-angle offsets,
 * then a pseudo-random sample of 32-bit angles. */
TEST(trig_q30_error_bound)
{
    uint32_t a, k, x = 12345u;
    double worst = 0.0;
    for (k = 0; k < 4u; k++) {
        for (a = 0; a < 65536u; a++) {
            uint32_t ang = (a << 16) | (k * 0x3FFFu);
            q31_t s, c;
            trig_sincos_q30(ang, &s, &c);
            worst = fmax(worst, fabs(s / 1073741824.0 - sin(turn_rad(ang))));
            worst = fmax(worst, fabs(c / 1073741824.0 - cos(turn_rad(ang))));
        }
    }
    for (k = 0; k < 300000u; k++) {
        q31_t s, c;
        x = x * 1664525u + 1013904223u;
        trig_sincos_q30(x, &s, &c);
        worst = fmax(worst, fabs(s / 1073741824.0 - sin(turn_rad(x))));
        worst = fmax(worst, fabs(c / 1073741824.0 - cos(turn_rad(x))));
    }
    CHECK(worst <= Q30_TOL);
    printf("note: trig Q30 max error %.3g (bound %.3g)\n", worst, Q30_TOL);
}

/* Symmetries: a half turn on negates both values to within 1 LSB of Q30 (the products truncate
 * towards -inf, trig.h); the angle wraps at 2^32; Q31 never reaches Q31_MIN and stays within
 * the Q30 bound. */
TEST(trig_symmetry_and_q31)
{
    uint32_t a;
    for (a = 0; a < 65536u; a++) {
        q31_t s0, c0, s1, c1;
        uint32_t ang = a * 32768u + a;
        trig_sincos_q30(ang, &s0, &c0);
        trig_sincos_q30(ang + 0x80000000u, &s1, &c1);
        if (abs(s1 + s0) > 1 || abs(c1 + c0) > 1) {
            CHECK_NEAR(s1, -s0, 1);
            CHECK_NEAR(c1, -c0, 1);
            break;
        }
        trig_sincos_q31(ang, &s1, &c1);
        if (s1 == Q31_MIN || c1 == Q31_MIN ||
            fabs(s1 / 2147483648.0 - sin(turn_rad(ang))) > Q30_TOL ||
            fabs(c1 / 2147483648.0 - cos(turn_rad(ang))) > Q30_TOL) {
            CHECK_NEAR(s1 / 2147483648.0, sin(turn_rad(ang)), Q30_TOL);
            CHECK_NEAR(c1 / 2147483648.0, cos(turn_rad(ang)), Q30_TOL);
            break;
        }
    }
    {
        q31_t s, c;
        trig_sincos_q31(0x40000000u, &s, &c);   /* sin(90 deg) = 1 - h^2/16 at the node */
        CHECK_NEAR(s / 2147483648.0, 1.0, Q30_TOL);
        CHECK_EQ_INT(c, 0);
        trig_sincos_q31(0u, &s, &c);
        CHECK_EQ_INT(s, 0);
        CHECK_NEAR(c / 2147483648.0, 1.0, Q30_TOL);
        trig_sincos_q31(0x80000000u, &s, &c);
        CHECK_NEAR(c / 2147483648.0, -1.0, Q30_TOL);
        CHECK(c > Q31_MIN);
    }
}
