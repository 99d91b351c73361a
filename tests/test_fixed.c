/* firmware/fixed.h: every primitive against an exact integer reference (128-bit where the
 * operands are 64-bit), exhaustively where the domain allows, else on its edges plus a fixed
 * pseudo-random sample. All tolerances are zero: these are exact integer functions. */
#include "check.h"
#include "fixed.h"

#include <stdint.h>

typedef __int128 i128;   /* gcc/clang on 64-bit hosts: the exact reference for 64-bit ops */

/* xorshift64*: a fixed, reproducible sample. */
static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static uint64_t rnd64(void)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return rng_state * 0x2545F4914F6CDD1Dull;
}
static int32_t rnd32(void) { return (int32_t)(uint32_t)(rnd64() >> 32); }

/* floor(x / 2^n) in exact integer arithmetic (C division truncates toward zero). */
static i128 floor_div_pow2(i128 x, unsigned n)
{
    i128 d = (i128)1 << n, q = x / d;
    return (x % d != 0 && x < 0) ? q - 1 : q;
}

static const int32_t edges32[] = { 0, 1, -1, 2, -2, 3, -3, 32767, -32768, 32768, -32769, 65535, -65536,
                                   131071, -131072, 131072, -131073,
                                   0x3FFFFFFF, -0x40000000, 0x7FFFFFFE, 0x7FFFFFFF, -0x7FFFFFFF,
                                   -0x7FFFFFFF - 1 };
#define N_EDGES ((int)(sizeof edges32 / sizeof edges32[0]))

/* The project relies on gcc's arithmetic (sign-extending) right shift of negative values. */
TEST(fixed_arithmetic_shift_is_floor)
{
    int i, k;
    unsigned n;
    for (n = 0; n < 32u; n++) {
        CHECK_EQ_INT(fx_asr32(-1, n), -1);
        CHECK_EQ_INT(fx_asr32(Q31_MIN, n), floor_div_pow2(Q31_MIN, n));
        for (i = 0; i < N_EDGES; i++) {
            CHECK_EQ_INT(fx_asr32(edges32[i], n), floor_div_pow2(edges32[i], n));
        }
        for (k = 0; k < 20000; k++) {
            int32_t x = rnd32();
            if (fx_asr32(x, n) != floor_div_pow2(x, n)) {
                CHECK_EQ_INT(fx_asr32(x, n), floor_div_pow2(x, n));
                break;
            }
        }
    }
    for (n = 0; n < 64u; n++) {
        CHECK_EQ_INT(fx_asr64(-1, n), -1);
        for (k = 0; k < 5000; k++) {
            int64_t x = (int64_t)rnd64();
            if ((i128)fx_asr64(x, n) != floor_div_pow2(x, n)) {
                CHECK_EQ_INT(fx_asr64(x, n), (long long)floor_div_pow2(x, n));
                break;
            }
        }
    }
    CHECK_EQ_INT(fx_sign_mask(-5), -1);
    CHECK_EQ_INT(fx_sign_mask(Q31_MIN), -1);
    CHECK_EQ_INT(fx_sign_mask(0), 0);
    CHECK_EQ_INT(fx_sign_mask(Q31_MAX), 0);
}

/* Round half up: floor(x / 2^n + 1/2), with no overflow at the ends of the range. */
TEST(fixed_rounding_shift_half_up)
{
    int i, k;
    unsigned n;
    for (n = 1; n < 32u; n++) {
        for (i = 0; i < N_EDGES; i++) {
            i128 want = floor_div_pow2((i128)edges32[i] + ((i128)1 << (n - 1)), n);
            CHECK_EQ_INT(fx_rshr32(edges32[i], n), (long long)want);
        }
        for (k = 0; k < 20000; k++) {
            int32_t x = rnd32();
            i128 want = floor_div_pow2((i128)x + ((i128)1 << (n - 1)), n);
            if ((i128)fx_rshr32(x, n) != want) {
                CHECK_EQ_INT(fx_rshr32(x, n), (long long)want);
                break;
            }
        }
    }
    /* exact halves go up, on both signs */
    CHECK_EQ_INT(fx_rshr32(1, 1), 1);
    CHECK_EQ_INT(fx_rshr32(-1, 1), 0);
    CHECK_EQ_INT(fx_rshr32(-3, 1), -1);
    CHECK_EQ_INT(fx_rshr32(Q31_MAX, 16), 32768);
    for (n = 1; n < 63u; n++) {
        for (k = 0; k < 5000; k++) {
            int64_t x = (int64_t)rnd64();
            i128 want = floor_div_pow2((i128)x + ((i128)1 << (n - 1)), n);
            if ((i128)fx_rshr64(x, n) != want) {
                CHECK_EQ_INT(fx_rshr64(x, n), (long long)want);
                break;
            }
        }
        CHECK_EQ_INT(fx_rshr64(INT64_MAX, n), (long long)floor_div_pow2((i128)INT64_MAX + ((i128)1 << (n - 1)), n));
    }
}

/* The high-word rules: floor, round half up, and the x4 of the Q61 accumulators. */
TEST(fixed_high_word)
{
    int k;
    for (k = 0; k < 200000; k++) {
        int64_t x = (int64_t)rnd64();
        if (k < 4) {   /* the top of the range minus 2^31: fx_hi32_round's result must fit */
            x = k == 0 ? INT64_MIN : (k == 1 ? INT64_MAX - 0x80000000LL : (k == 2 ? -1 : 0x7FFFFFFF));
        }
        if ((i128)fx_hi32(x) != floor_div_pow2(x, 32) ||
            (i128)fx_hi32_round(x) != floor_div_pow2((i128)x + ((i128)1 << 31), 32)) {
            CHECK_EQ_INT(fx_hi32(x), (long long)floor_div_pow2(x, 32));
            CHECK_EQ_INT(fx_hi32_round(x), (long long)floor_div_pow2((i128)x + ((i128)1 << 31), 32));
            break;
        }
        x = fx_asr64(x, 3);   /* |x| < 2^61: the documented range of q31_from_acc61 */
        if ((i128)q31_from_acc61(x) != floor_div_pow2(x, 32) * 4) {
            CHECK_EQ_INT(q31_from_acc61(x), (long long)(floor_div_pow2(x, 32) * 4));
            break;
        }
    }
}

static int32_t clamp(i128 x, int32_t lo, int32_t hi)
{
    return x < lo ? lo : (x > hi ? hi : (int32_t)x);
}

/* Q15: saturation over a window around the range; add, sub and mul for every a against 515
 * values of b (every 128th, and the edges). */
TEST(fixed_q15_exhaustive)
{
    int32_t x, a, b;
    for (x = -(1 << 17); x <= (1 << 17); x++) {
        if (q15_sat(x) != clamp(x, -32768, 32767)) {
            CHECK_EQ_INT(q15_sat(x), clamp(x, -32768, 32767));
            break;
        }
    }
    CHECK_EQ_INT(q15_sat(Q31_MAX), 32767);
    CHECK_EQ_INT(q15_sat(Q31_MIN), -32768);
    for (a = -32768; a <= 32767; a++) {
        int bad = 0;
        for (b = -32768; b <= 32767 && !bad; b += (b > -32760 && b < 32760) ? 128 : 1) {
            i128 prod = (i128)a * b;
            bad = q15_add_sat((q15_t)a, (q15_t)b) != clamp(a + b, -32768, 32767) ||
                  q15_sub_sat((q15_t)a, (q15_t)b) != clamp(a - b, -32768, 32767) ||
                  q15_mul((q15_t)a, (q15_t)b) != clamp(floor_div_pow2(prod + (1 << 14), 15), -32768, 32767);
            if (bad) {
                CHECK_EQ_INT(q15_add_sat((q15_t)a, (q15_t)b), clamp(a + b, -32768, 32767));
                CHECK_EQ_INT(q15_sub_sat((q15_t)a, (q15_t)b), clamp(a - b, -32768, 32767));
                CHECK_EQ_INT(q15_mul((q15_t)a, (q15_t)b),
                             clamp(floor_div_pow2(prod + (1 << 14), 15), -32768, 32767));
            }
        }
        if (bad) {
            break;
        }
    }
    CHECK_EQ_INT(q15_mul(Q15_MIN, Q15_MIN), 32767);   /* (-1) * (-1) saturates */
}

/* Q31: every pair of edges, then a pseudo-random sample. */
TEST(fixed_q31_ops)
{
    int i, j, k;
    for (k = 0; k < N_EDGES * N_EDGES + 500000; k++) {
        int32_t a, b;
        i128 prod;
        if (k < N_EDGES * N_EDGES) {
            i = k / N_EDGES;
            j = k % N_EDGES;
            a = edges32[i];
            b = edges32[j];
        } else {
            a = rnd32();
            b = rnd32();
        }
        prod = (i128)a * b;
        if (q31_add_sat(a, b) != clamp((i128)a + b, Q31_MIN, Q31_MAX) ||
            q31_sub_sat(a, b) != clamp((i128)a - b, Q31_MIN, Q31_MAX) ||
            q31_mul(a, b) != clamp(floor_div_pow2(prod + ((i128)1 << 30), 31), Q31_MIN, Q31_MAX) ||
            (b != Q31_MIN && (i128)q31_mulk(a, b) != floor_div_pow2(prod + ((i128)1 << 30), 31)) ||
            q31_sat((int64_t)a * 3) != clamp((i128)a * 3, Q31_MIN, Q31_MAX)) {
            CHECK_EQ_INT(q31_add_sat(a, b), clamp((i128)a + b, Q31_MIN, Q31_MAX));
            CHECK_EQ_INT(q31_sub_sat(a, b), clamp((i128)a - b, Q31_MIN, Q31_MAX));
            CHECK_EQ_INT(q31_mul(a, b), clamp(floor_div_pow2(prod + ((i128)1 << 30), 31), Q31_MIN, Q31_MAX));
            CHECK_EQ_INT(q31_sat((int64_t)a * 3), clamp((i128)a * 3, Q31_MIN, Q31_MAX));
            break;
        }
    }
    CHECK_EQ_INT(q31_mul(Q31_MIN, Q31_MIN), Q31_MAX);
    CHECK_EQ_INT(q31_abs_sat(Q31_MIN), Q31_MAX);
    CHECK_EQ_INT(q31_abs_sat(-7), 7);
    CHECK_EQ_INT(q31_abs_sat(7), 7);
}

/* The branch-free helpers the observer uses for limits and angles. */
TEST(fixed_wrap_outside_negate)
{
    int k;
    CHECK_EQ_INT(fx_wrap_diff(5u, 0xFFFFFFFBu), 10);            /* across the wrap, forwards */
    CHECK_EQ_INT(fx_wrap_diff(0xFFFFFFFBu, 5u), -10);
    CHECK_EQ_INT(fx_wrap_diff(0x80000000u, 0u), Q31_MIN);       /* half a turn reads as -1/2 */
    CHECK_EQ_INT(fx_outside(0, 0u), 0);
    CHECK_EQ_INT(fx_outside(1, 0u), 1);
    CHECK_EQ_INT(fx_outside(-1, 0u), 1);
    CHECK_EQ_INT(fx_outside(Q31_MIN, 0x7FFFFFFFu), 1);
    CHECK_EQ_INT(fx_outside(-Q31_MAX, 0x7FFFFFFFu), 0);
    CHECK_EQ_INT(fx_outside(Q31_MAX, 0x7FFFFFFFu), 0);
    for (k = 0; k < 500000; k++) {
        uint32_t a = (uint32_t)rnd32(), b = (uint32_t)rnd32();
        int32_t x = rnd32(), m = (k & 1) ? -1 : 0;
        uint32_t lim = (uint32_t)rnd32() >> (k % 32) >> 1;   /* 0 .. 2^31 - 1, all magnitudes */
        i128 d = (i128)a - b;
        d = d >= ((i128)1 << 31) ? d - ((i128)1 << 32) : (d < -((i128)1 << 31) ? d + ((i128)1 << 32) : d);
        if (fx_wrap_diff(a, b) != d || fx_outside(x, lim) != (x < -(int64_t)lim || x > (int64_t)lim) ||
            (x != Q31_MIN && fx_negate_if(x, m) != (m != 0 ? -x : x)) || fx_opaque(x) != x) {
            CHECK_EQ_INT(fx_wrap_diff(a, b), (long long)d);
            CHECK_EQ_INT(fx_outside(x, lim), (x < -(int64_t)lim || x > (int64_t)lim));
            break;
        }
    }
}

/* Sticky saturation (the portable side of FX_ACLE_SAT, which the host runs; the target's SSAT
 * and Q flag give the same values and answer, tests/sh/target_qemu.sh compares the two bit for
 * bit): values clamped to [-2^15, 2^15) and [-2^17, 2^17), and the flag set once any value was
 * clamped and cleared by fx_sat_clear only. */
TEST(fixed_sticky_saturation)
{
    int i, k;
    fx_sat_t f;
    for (i = 0; i < N_EDGES; i++) {
        int32_t x = edges32[i];
        int32_t w16 = x < -32768 ? -32768 : (x > 32767 ? 32767 : x);
        int32_t w18 = x < -131072 ? -131072 : (x > 131071 ? 131071 : x);
        (void)fx_sat_clear(&f, 0u);
        CHECK_EQ_INT(fx_ssat16(x, &f), w16);
        CHECK_EQ_INT(fx_sat_occurred(&f), w16 != x);
        (void)fx_sat_clear(&f, 0u);
        CHECK_EQ_INT(fx_ssat18(x, &f), w18);
        CHECK_EQ_INT(fx_sat_occurred(&f), w18 != x);
    }
    /* sticky: one saturation among many in-range values stays seen */
    (void)fx_sat_clear(&f, 0u);
    (void)fx_ssat16(40000, &f);
    for (k = -1000; k <= 1000; k++) {
        (void)fx_ssat16(k, &f);
        (void)fx_ssat18(k * 100, &f);
    }
    CHECK_EQ_INT(fx_sat_occurred(&f), 1);
    (void)fx_sat_clear(&f, 0u);
    CHECK_EQ_INT(fx_sat_occurred(&f), 0);
}

/* fx_mla_hi32 = a + floor(n m / 2^32), fx_mls_hi32 = floor((a 2^32 - n m) / 2^32) (SMMLA and
 * SMMLS on the target), against exact 128-bit arithmetic. */
TEST(fixed_mla_mls_hi32)
{
    int i, j, k;
    for (k = 0; k < 400000 + N_EDGES * N_EDGES; k++) {
        int32_t a, n, m;
        i128 mla, mls;
        if (k < N_EDGES * N_EDGES) {
            i = k / N_EDGES;
            j = k % N_EDGES;
            a = edges32[(i + j) % N_EDGES] / 4;   /* the sum must fit: |a| + |nm / 2^32| < 2^31 */
            n = edges32[i];
            m = edges32[j];
        } else {
            a = rnd32() / 4;
            n = rnd32();
            m = rnd32();
        }
        mla = (i128)a + floor_div_pow2((i128)n * m, 32u);
        mls = floor_div_pow2((i128)a * ((i128)1 << 32) - (i128)n * m, 32u);
        if (fx_mla_hi32(a, n, m) != mla || fx_mls_hi32(a, n, m) != mls) {
            CHECK_EQ_INT(fx_mla_hi32(a, n, m), (long long)mla);
            CHECK_EQ_INT(fx_mls_hi32(a, n, m), (long long)mls);
            break;
        }
    }
}

/* fx_load2 / fx_store2 (LDRD / STRD on the target): each word of the pair read and written in
 * its place, the words around it untouched. */
TEST(fixed_load2_store2)
{
    int32_t w[4] = {0x11111111, -0x22222222, 0x7FFFFFFF, 0x44444444};
    int32_t lo = 0, hi = 0;
    fx_load2(&w[1], &w[2], &lo, &hi);
    CHECK_EQ_INT(lo, -0x22222222);
    CHECK_EQ_INT(hi, 0x7FFFFFFF);
    fx_store2(&w[1], &w[2], Q31_MIN, 5);
    CHECK_EQ_INT(w[0], 0x11111111);
    CHECK_EQ_INT(w[1], Q31_MIN);
    CHECK_EQ_INT(w[2], 5);
    CHECK_EQ_INT(w[3], 0x44444444);
}

/* The estimators' products (floor(a b / 2^sh) saturated, 32- and 64-bit operand), the clamp,
 * the absolute value and the power of two, against exact 128-bit arithmetic: every shift on the edges and a sample. */
static int64_t edge64(int k)
{
    static const int64_t e[] = { 0, 1, -1, 0x7FFFFFFF, -0x7FFFFFFF - 1, 0x80000000LL,
                                 -0x80000001LL, 0xFFFFFFFFLL, 0x100000000LL, -0x100000000LL,
                                 INT64_MAX, INT64_MIN, 0x123456789ABCDEFLL, -0x123456789ABCDEFLL };
    return e[k % (int)(sizeof e / sizeof e[0])];
}

TEST(fixed_mul_asr_sat)
{
    int i, j, k;
    unsigned sh;
    for (sh = 0; sh < 64u; sh++) {
        for (k = 0; k < N_EDGES * N_EDGES + 20000; k++) {
            int32_t a = (k < N_EDGES * N_EDGES) ? edges32[k / N_EDGES] : rnd32();
            int32_t b = (k < N_EDGES * N_EDGES) ? edges32[k % N_EDGES] : (rnd32() >> (k % 31));
            int64_t x = (k < N_EDGES * N_EDGES) ? edge64(k) : ((int64_t)rnd64() >> (k % 63));
            i128 want = clamp(floor_div_pow2((i128)a * b, sh), Q31_MIN, Q31_MAX);
            i128 want64 = clamp(floor_div_pow2((i128)x * b, sh), Q31_MIN, Q31_MAX);
            if (fx_mul_asr_sat(a, b, sh) != want ||
                (b != -1 && fx_mul64_asr_sat(x, b, sh) != want64)) {
                CHECK_EQ_INT(fx_mul_asr_sat(a, b, sh), (long long)want);
                CHECK_EQ_INT(fx_mul64_asr_sat(x, b, sh), (long long)want64);
                break;
            }
        }
    }
    CHECK_EQ_INT(fx_mul_asr_sat(Q31_MIN, Q31_MIN, 0u), Q31_MAX);   /* 2^62 saturates */
    CHECK_EQ_INT(fx_mul_asr_sat(Q31_MIN, Q31_MIN, 31u), Q31_MAX);  /* 2^31: one beyond */
    CHECK_EQ_INT(fx_mul_asr_sat(Q31_MIN, Q31_MIN, 32u), 0x40000000);
    CHECK_EQ_INT(fx_mul_asr_sat(Q31_MIN, Q31_MAX, 31u), -0x7FFFFFFF);
    CHECK_EQ_INT(fx_mul_asr_sat(-1, 1, 63u), -1);                  /* floor, not truncation */
    CHECK_EQ_INT(fx_mul64_asr_sat(INT64_MAX, Q31_MAX, 63u), Q31_MAX - 1);   /* 2^31 - 1 - 2^-32 */
    CHECK_EQ_INT(fx_mul64_asr_sat(INT64_MIN, Q31_MIN, 63u), Q31_MAX);       /* 2^31 saturates */
    CHECK_EQ_INT(fx_mul64_asr_sat(INT64_MIN, Q31_MAX, 62u), -0x7FFFFFFF - 1);
    CHECK_EQ_INT(fx_mul64_asr_sat(0x100000000LL, 2, 0u), Q31_MAX);
    CHECK_EQ_INT(fx_mul64_asr_sat(-0x100000000LL, 2, 0u), Q31_MIN);
    CHECK_EQ_INT(fx_mul64_asr_sat(-3, 1, 1u), -2);
    /* the one exception: k = -1, |x| / 2^sh just beyond int32 and x a multiple of 2^sh */
    CHECK_EQ_INT(fx_mul64_asr_sat(0x80000000LL, -1, 0u), Q31_MIN + 1);
    for (i = 0; i < N_EDGES; i++) {
        for (j = 0; j < N_EDGES; j++) {
            int32_t lo = edges32[i] < edges32[j] ? edges32[i] : edges32[j];
            int32_t hi = edges32[i] < edges32[j] ? edges32[j] : edges32[i];
            for (k = 0; k < N_EDGES; k++) {
                int32_t x = edges32[k];
                CHECK_EQ_INT(fx_clamp32(x, lo, hi), x < lo ? lo : (x > hi ? hi : x));
            }
        }
    }
    for (k = 0; k < N_EDGES + 100000; k++) {   /* fx_abs32 on its domain, x > Q31_MIN */
        int32_t x = (k < N_EDGES) ? edges32[k] : rnd32();
        if (x != Q31_MIN && (i128)fx_abs32(x) != ((i128)x < 0 ? -(i128)x : (i128)x)) {
            CHECK_EQ_INT(fx_abs32(x), (x < 0) ? -(long long)x : (long long)x);
            break;
        }
    }
    for (sh = 0; sh <= 62u; sh++) {
        CHECK_EQ_INT(fx_pow2(sh), (long long)((i128)1 << sh));
    }
}
