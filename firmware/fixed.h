/* Fixed-point types and every arithmetic rule of the project: saturation, rounding, shifts.
 *
 * Formats: q15_t holds x * 2^15 for x in [-1, 1); q31_t holds x * 2^31 for x in [-1, 1).
 * Two rules, each written once: "round half up" (floor of x + half an LSB: fx_rshr32/64, and
 * fx_hi32_round for a 64-bit accumulator), and truncation (floor: fx_asr32/64, fx_hi32, and
 * q31_from_acc61, which every Q31 output of the observer goes through).
 *
 * This is the only file with right shifts of signed values. C99 leaves them
 * implementation-defined (6.5.7p5); gcc documents them as arithmetic (sign-extending), and the
 * project relies on that (tests/test_fixed.c checks it). The conversion of an out-of-range
 * unsigned value to a signed type (fx_wrap_diff) is likewise implementation-defined, and gcc
 * defines it as reduction modulo 2^N. Left shifts of negative values are undefined in C99, so
 * none is written anywhere: scaling up is a multiplication by a power of two.
 *
 * Everything is static inline and plain C, with one exception behind one switch (FX_ACLE_SAT,
 * below): on a core with the DSP extension the sticky saturation of fx_ssat16/18() is SSAT and
 * the Q flag (ACLE intrinsics), fx_mla_hi32/fx_mls_hi32() are SMMLA/SMMLS and
 * fx_load2/fx_store2() LDRD/STRD; elsewhere (the host, Cortex-M0+, RISC-V) they are plain C
 * with bit for bit the same results and the same
 * "saturated" answer (tests/test_fixed.c; tests/sh/target_qemu.sh compares the two builds).
 * On Cortex-M4 gcc maps the 64-bit products to SMULL/SMLAL. The one other compiler-specific
 * line is the empty asm of fx_opaque(), an optimisation barrier that emits nothing. */
#ifndef FIXED_H
#define FIXED_H

#include <stdbool.h>
#include <stdint.h>

/* The one switch: cores with the DSP extension's saturation and Q flag (Cortex-M4/M7) take the
 * ACLE intrinsics and two DSP instructions below; every other build the portable C, which gives
 * the same values bit for bit. */
#if defined(__ARM_FEATURE_SAT) && defined(__ARM_FEATURE_QBIT) && defined(__ARM_FEATURE_DSP)
#define FX_ACLE_SAT 1
#include <arm_acle.h>
#else
#define FX_ACLE_SAT 0
#endif

typedef int16_t q15_t;
typedef int32_t q31_t;

#define Q15_MAX ((q15_t)0x7FFF)
#define Q15_MIN ((q15_t)(-0x7FFF - 1))
#define Q31_MAX ((q31_t)0x7FFFFFFF)
#define Q31_MIN ((q31_t)(-0x7FFFFFFF - 1))

/* Arithmetic shift right: floor(x / 2^n), 0 <= n <= 31 (resp. 63). */
static inline int32_t fx_asr32(int32_t x, unsigned n) { return x >> n; }
static inline int64_t fx_asr64(int64_t x, unsigned n) { return x >> n; }

/* x unchanged, with its value range hidden from the optimizer: gcc otherwise proves facts
 * such as "x is even" or "x >= 0" and rewrites (int64_t)x * y into a full 64 x 64 multiply
 * (3 instructions and a register) instead of one SMULL/SMLAL. Generates no instruction and
 * never changes a result; other compilers get the plain function. */
#if defined(__GNUC__)
static inline int32_t fx_opaque(int32_t x)
{
    __asm__("" : "+r"(x));
    return x;
}
#else
static inline int32_t fx_opaque(int32_t x) { return x; }
#endif

/* RARE(cond): the condition of a rare event (a rail, a limit, a jump), so that gcc lays the
 * common path out straight and the event's work aside (the interrupt's budget counts its
 * worst path). gcc 12 drops the hint when it is given as `(cond) ? 1L : 0L`: the conversion
 * must be a cast (docs/misra-deviations.md). Other compilers get the plain condition. */
#if defined(__GNUC__)
#define RARE(cond) (__builtin_expect((long)(cond), 0L) != 0L)
#else
#define RARE(cond) (cond)
#endif

/* The high word of a 64-bit value: floor(x / 2^32). With x = a*b this is the Cortex-M
 * SMULL/SMLAL high register, so an accumulator in units of 2^-32 costs no shift at all. */
static inline int32_t fx_hi32(int64_t x) { return (int32_t)(x >> 32); }

/* A Q31 result from a 64-bit accumulator of Q30 x Q31 (or Q31 x Q30) products, acc / 2^30,
 * truncated to a multiple of 4 LSB: one shift of the high word. |acc| < 2^61 (the result fits). */
static inline q31_t q31_from_acc61(int64_t acc) { return fx_hi32(acc) * 4; }

/* Rounding shift right, round half up: floor(x / 2^n + 1/2), 1 <= n. Written as the floor
 * plus the first bit shifted out, so that it cannot overflow even at the top of the range. */
static inline int32_t fx_rshr32(int32_t x, unsigned n) { return (x >> n) + ((x >> (n - 1u)) & 1); }
static inline int64_t fx_rshr64(int64_t x, unsigned n)
{
    unsigned m = n - 1u;
    int64_t floor_part = x >> n;
    int64_t below = x >> m;
    return floor_part + (below & 1);
}

/* Saturate to the Q15 / Q31 range. Written as max, then min, then the narrowing: gcc 12 turns
 * this form into SSAT and keeps later 64-bit products of the result as SMULL (with the cast
 * inside the min expression it falls back to a full 64 x 64 multiply). */
static inline q15_t q15_sat(int32_t x)
{
    int32_t y = x < Q15_MIN ? Q15_MIN : x;
    y = y > Q15_MAX ? Q15_MAX : y;
    return (q15_t)y;
}
static inline q31_t q31_sat(int64_t x)
{
    int64_t y = x < Q31_MIN ? Q31_MIN : x;
    y = y > Q31_MAX ? Q31_MAX : y;
    return (q31_t)y;
}

/* Sticky saturation: x = fx_sat_clear(&f, x) once, on a value every saturation below is
 * computed from, then any number of fx_ssat16() (to [-2^15, 2^15),
 * the Q15 range) and fx_ssat18() (to [-2^17, 2^17)), then fx_sat_occurred() is 1 if any of
 * them saturated, else 0. The state lives in *f on the portable path and in the core's Q flag
 * (APSR.Q) with the ACLE intrinsics, where *f is unused: clear is one MSR, each saturation
 * one SSAT, occurred MRS/UBFX. The Q flag is part of the xPSR an exception stacks and restores,
 * so an interrupt of higher priority cannot disturb it; clear comes first because a handler
 * starts with whatever the interrupted code left in it. Between clear and occurred nothing else
 * may set it: gcc compiles no plain C clamp to SSAT in a function that reads Q. */
typedef struct {
    uint32_t any;   /* portable path: 1 once a value saturated */
} fx_sat_t;

#if FX_ACLE_SAT
/* Clear: one MSR of 0 to APSR_nzcvq (the condition flags are dead at a clear; ACLE's
 * __set_saturation_occurred(0) is MRS/BFI/MSR, to keep them). gcc does not know that the asm
 * writes Q, so the order comes from the data: `dep` passes through the asm, and every
 * saturation computed from the returned value follows the clear. */
static inline uint32_t fx_sat_clear(fx_sat_t *f, uint32_t dep)
{
    uint32_t x = dep;
    (void)f;
    __asm__ volatile("msr APSR_nzcvq, %1" : "+r"(x) : "r"(0u) : "cc");
    return x;
}
/* gcc 12's arm_acle.h expands __ssat into an int32_t initialised from its unsigned builtin, a
 * -Wsign-conversion warning inside the macro; the value is the saturated int32 either way. */
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wsign-conversion"
#endif
static inline int32_t fx_ssat16(int32_t x, fx_sat_t *f)
{
    (void)f;
    return __ssat(x, 16);
}
static inline int32_t fx_ssat18(int32_t x, fx_sat_t *f)
{
    (void)f;
    return __ssat(x, 18);
}
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
static inline uint32_t fx_sat_occurred(const fx_sat_t *f)
{
    (void)f;
    return (uint32_t)__saturation_occurred();
}
/* a + hi32(n * m) and hi32(a 2^32 - n * m): SMMLA and SMMLS, which ACLE has no intrinsic for
 * (gcc 12 emits SMULL and an add). Pure asm: gcc still schedules and removes them freely. The
 * (void) uses are for static analysis, which does not see the asm's operands. */
static inline int32_t fx_mla_hi32(int32_t a, int32_t n, int32_t m)
{
    int32_t r;
    __asm__("smmla %0, %1, %2, %3" : "=r"(r) : "r"(n), "r"(m), "r"(a));
    (void)a;
    (void)n;
    (void)m;
    return r;
}
static inline int32_t fx_mls_hi32(int32_t a, int32_t n, int32_t m)
{
    int32_t r;
    __asm__("smmls %0, %1, %2, %3" : "=r"(r) : "r"(n), "r"(m), "r"(a));
    (void)a;
    (void)n;
    (void)m;
    return r;
}
/* *p and *q, two words that are adjacent (q is the word after p: the caller checks it at
 * compile time), in one LDRD: gcc 12 pairs adjacent loads only now and then. Both words are
 * the asm's memory operands, so that gcc knows what it reads; an address LDRD cannot encode
 * (register offset, beyond +-1020) fails to assemble rather than run wrong. */
static inline void fx_load2(const int32_t *p, const int32_t *q, int32_t *lo, int32_t *hi)
{
    int32_t a, b;
    __asm__("ldrd %0, %1, %2" : "=r"(a), "=r"(b) : "m"(*p), "m"(*q));
    (void)p;
    (void)q;
    *lo = a;
    *hi = b;
}
/* *p = lo and *q = hi, two adjacent words as for fx_load2(), in one STRD. */
static inline void fx_store2(int32_t *p, int32_t *q, int32_t lo, int32_t hi)
{
    __asm__("strd %2, %3, %0" : "=m"(*p), "=m"(*q) : "r"(lo), "r"(hi));
    (void)p;
    (void)q;
    (void)lo;
    (void)hi;
}
#else
static inline void fx_load2(const int32_t *p, const int32_t *q, int32_t *lo, int32_t *hi)
{
    *lo = *p;
    *hi = *q;
}
static inline void fx_store2(int32_t *p, int32_t *q, int32_t lo, int32_t hi)
{
    *p = lo;
    *q = hi;
}
static inline uint32_t fx_sat_clear(fx_sat_t *f, uint32_t dep)
{
    f->any = 0u;
    return dep;
}
/* In range, x - lo < -2 lo unsigned, is one compare and the common path; the clamp and the
 * flag are the rare event's (a branch: the clamp, the compare and the OR as selects cost the
 * host replay ~10 instructions a saturation, four a sample). */
static inline int32_t fx_ssat_bits(int32_t x, int32_t lo, fx_sat_t *f)
{
    int32_t y = x;
    if (RARE(((uint32_t)x - (uint32_t)lo) >= (uint32_t)(-2 * lo))) {
        y = (x < lo) ? lo : ((-lo) - 1);
        f->any = 1u;
    }
    return y;
}
static inline int32_t fx_ssat16(int32_t x, fx_sat_t *f) { return fx_ssat_bits(x, -0x8000, f); }
static inline int32_t fx_ssat18(int32_t x, fx_sat_t *f) { return fx_ssat_bits(x, -0x20000, f); }
static inline uint32_t fx_sat_occurred(const fx_sat_t *f) { return f->any; }
static inline int32_t fx_mla_hi32(int32_t a, int32_t n, int32_t m)
{
    return a + fx_hi32((int64_t)n * m);
}
static inline int32_t fx_mls_hi32(int32_t a, int32_t n, int32_t m)
{
    return fx_hi32(((int64_t)a * 0x100000000LL) - ((int64_t)n * m));
}
#endif

/* Saturating add and subtract. */
static inline q15_t q15_add_sat(q15_t a, q15_t b) { return q15_sat((int32_t)a + b); }
static inline q15_t q15_sub_sat(q15_t a, q15_t b) { return q15_sat((int32_t)a - b); }
static inline q31_t q31_add_sat(q31_t a, q31_t b) { return q31_sat((int64_t)a + b); }
static inline q31_t q31_sub_sat(q31_t a, q31_t b) { return q31_sat((int64_t)a - b); }

/* Products, rounded half up; the only out-of-range case, (-1) * (-1), saturates to MAX. */
static inline q15_t q15_mul(q15_t a, q15_t b) { return q15_sat(fx_rshr32((int32_t)a * b, 15u)); }
static inline q31_t q31_mul(q31_t a, q31_t b) { return q31_sat(fx_rshr64((int64_t)a * b, 31u)); }

/* a * k in Q31, rounded half up, for a coefficient k > Q31_MIN: |a * k| < 2^62, so the result
 * always fits and needs no saturation (the cheap form for calibration constants). */
static inline q31_t q31_mulk(q31_t a, q31_t k) { return (q31_t)fx_rshr64((int64_t)a * k, 31u); }

/* |x|, saturating (|Q31_MIN| -> Q31_MAX). */
static inline q31_t q31_abs_sat(q31_t x) { return (x < 0) ? ((x == Q31_MIN) ? Q31_MAX : -x) : x; }

/* |x| for x > Q31_MIN: where the range is known, without q31_abs_sat's saturation (which costs
 * the diagnosis' interrupt path instructions). */
static inline int32_t fx_abs32(int32_t x) { return (x < 0) ? -x : x; }

/* x limited to [lo, hi], lo <= hi. */
static inline int32_t fx_clamp32(int32_t x, int32_t lo, int32_t hi)
{
    return (x < lo) ? lo : ((x > hi) ? hi : x);
}

/* 2^n as a 64-bit signed value, n <= 62: the shift is of an unsigned value, and the result
 * fits. */
static inline int64_t fx_pow2(unsigned n) { return (int64_t)(1ULL << n); }

/* floor(a b / 2^sh), saturated to int32, 0 <= sh <= 63: the product of two fixed-point formats
 * into a third, or of a value and a constant factor b 2^-sh (the estimators' calib.h est_k_t). */
static inline int32_t fx_mul_asr_sat(int32_t a, int32_t b, unsigned sh)
{
    return q31_sat(fx_asr64((int64_t)a * b, sh));
}

/* floor(x k / 2^sh) for a 64-bit x, saturated to int32, 0 <= sh <= 63, without overflowing the
 * product: x = hi 2^s0 + lo with s0 = min(sh, 32) and 0 <= lo < 2^s0, so x k / 2^sh =
 * (hi k + lo k / 2^s0) / 2^(sh - s0). For s0 = 32, |hi| < 2^31; for s0 = sh, a |hi| beyond
 * int32 saturates the result anyway, for any k but -1 (there one LSB short of Q31_MIN when
 * lo = 0). Exact otherwise. */
static inline int32_t fx_mul64_asr_sat(int64_t x, int32_t k, unsigned sh)
{
    unsigned s0 = (sh < 32u) ? sh : 32u;
    int64_t hi = fx_asr64(x, s0);
    uint64_t lo_u = (uint64_t)x & ((1ULL << s0) - 1U);   /* x mod 2^s0 */
    int64_t lo = (int64_t)lo_u;
    int64_t t = ((int64_t)q31_sat(hi) * k) + fx_asr64(lo * k, s0);
    return q31_sat(fx_asr64(t, sh - s0));
}

/* -1 if x < 0, else 0 (the sign bit copied into every bit). */
static inline int32_t fx_sign_mask(int32_t x) { return x >> 31; }

/* -x if mask == -1, x if mask == 0, without a branch; x > Q31_MIN when negated. */
static inline int32_t fx_negate_if(int32_t x, int32_t mask) { return (x ^ mask) - mask; }

/* Round half up of x / 2^32 from the two halves of a 64-bit accumulator: the high word plus
 * the top bit of the low word (one ADD with a shifted operand on Arm). The result must fit:
 * x < 2^63 - 2^31. */
static inline int32_t fx_hi32_round(int64_t x)
{
    return fx_hi32(x) + (int32_t)((uint32_t)x >> 31);
}

/* x outside [-lim, lim] (lim <= 2^31 - 1), in one add and one unsigned compare. */
static inline bool fx_outside(int32_t x, uint32_t lim) { return ((uint32_t)x + lim) > (2u * lim); }

/* a - b of two wrapping unsigned quantities (angles: 2^32 = one turn) as the signed difference
 * in [-2^31, 2^31): the shortest way round. */
static inline int32_t fx_wrap_diff(uint32_t a, uint32_t b) { return (int32_t)(a - b); }

#endif
