/* Arbitrary observer inputs and the properties every output must have, shared by the observer
 * fuzz target (tests/fuzz/fuzz_observer.c), the soak (tests/fuzz/soak.c, make soak) and its
 * short version in make test (tests/test_diag.c). Header-only: each user is one program.
 *
 * Inputs lean towards the edges: each count is, by one selector byte, 0, the top rail, one
 * past it, 65535, mid-scale, mid-scale +-1, or uniform over the whole 16 bits; the angle
 * likewise, or a small step from the last one (so the PLL also tracks, not only jumps).
 *
 * Properties (props_check), each against something the observer does not compute itself:
 *  - the currents: a double-precision Clarke + Park of the same counts; when it lies inside
 *    the Q15 range and no count is at a rail, id and iq match it to 2 LSB and INPUT_SAT is
 *    clear only if so; when it leaves the range, INPUT_SAT is set (honest saturation);
 *  - a count at a rail always sets INPUT_SAT;
 *  - speed: |wm| <= max_speed as a Q31 of FS(wm) (to 1e-5: the limit is a whole number of
 *    turn32 per sample);
 *  - vx: |vx_q31| <= vx_lim;
 *  - the closed forms never sit at a Q31 rail (their full scales bound them over the whole
 *    input envelope, docs/observer.md), and Fzf + Fzr = m g cos(phi) exactly as fz_sum
 *    (modulo 2^32, as calib.h defines it);
 *  - with firmware/diag.h run after it: OBS_ST_INVALID set exactly when a diag bit stands. */
#ifndef OBS_PROPS_H
#define OBS_PROPS_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include "diag.h"
#include "estimates.h"
#include "observer.h"

typedef struct {
    uint64_t x;          /* PRNG state (props_rand) */
    uint16_t theta;      /* last angle count */
} props_gen_t;

static inline uint64_t props_rand(props_gen_t *g)
{
    /* splitmix64 */
    uint64_t z = (g->x += 0x9E3779B97F4A7C15u);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9u;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBu;
    return z ^ (z >> 31);
}

static inline uint16_t props_count(const obs_calib_t *c, uint8_t sel, uint16_t r)
{
    const uint16_t top = (uint16_t)((1u << c->adc_bits) - 1u), mid = (uint16_t)(1u << (c->adc_bits - 1u));
    switch (sel & 15u) {
    case 0: return 0u;
    case 1: return top;
    case 2: return (uint16_t)(top + 1u);
    case 3: return 0xFFFFu;
    case 4: return mid;
    case 5: return (uint16_t)(mid + 1u);
    case 6: return (uint16_t)(mid - 1u);
    case 7: return 1u;
    case 8: return (uint16_t)(top - 1u);
    case 9: case 10: case 11: return r;                          /* anything at all */
    default: return (uint16_t)(r & top);                         /* within the converter */
    }
}

/* A sample from 8 bytes (the fuzzer's) or from the generator (b == NULL). */
static inline void props_sample(props_gen_t *g, const obs_calib_t *c, const uint8_t *b, obs_sample_t *in)
{
    uint8_t sb[8];
    uint64_t r = props_rand(g);
    unsigned k;
    if (b == NULL) {
        for (k = 0; k < 8u; k++) {
            sb[k] = (uint8_t)(props_rand(g) >> 56);
        }
        b = sb;
    }
    in->ia_cnt = props_count(c, b[0], (uint16_t)(b[1] | (r & 0xFF00u)));
    in->ib_cnt = props_count(c, b[2], (uint16_t)(b[3] | ((r >> 16) & 0xFF00u)));
    in->ic_cnt = props_count(c, b[4], (uint16_t)(b[5] | ((r >> 32) & 0xFF00u)));
    in->three_phase = (uint16_t)((b[6] & 1u) != 0u);
    switch ((b[6] >> 1) & 7u) {
    case 0: g->theta = (uint16_t)(b[7] | (r >> 40));  break;          /* anywhere, any width */
    case 1: g->theta = (uint16_t)(g->theta + 1u); break;
    case 2: g->theta = (uint16_t)(g->theta - 1u); break;
    case 3: break;                                                   /* stuck */
    default: g->theta = (uint16_t)(g->theta + (int8_t)b[7]); break;  /* a step of any size */
    }
    in->theta_cnt = g->theta;
}

/* 0, or -1 with the broken property in why. */
static inline int props_check(const obs_calib_t *c, const obs_scales_t *fs, double max_speed_radps,
                       const obs_sample_t *in, const obs_output_t *o, char *why, size_t len)
{
    const uint32_t top = (1u << c->adc_bits) - 1u;
    const uint32_t cnt[3] = { in->ia_cnt, in->ib_cnt, in->ic_cnt };
    const unsigned nph = in->three_phase != 0u ? 3u : 2u;
    double i[3], ial, ibe, th, idr, iqr, wlim;
    int rail = 0;
    unsigned k;
    const q31_t q[11] = { o->tm_q31, o->wm_q31, o->ww_q31, o->dwm_q31, o->tw_q31, o->tas_q31,
                          o->fx_q31, o->fzf_q31, o->fzr_q31, o->ax_q31, o->vx_q31 };

    if ((o->status & OBS_ST_CALIB_INVALID) != 0u) {
        snprintf(why, len, "calibration refused");
        return -1;
    }
    for (k = 0; k < nph; k++) {
        uint32_t n = cnt[k] > top ? top : cnt[k];
        rail |= n == 0u || n == top;
        i[k] = ((double)n - (double)(top + 1u) / 2.0) / ((double)(top + 1u) / 2.0);
    }
    if (rail && (o->status & OBS_ST_INPUT_SAT) == 0u) {
        snprintf(why, len, "a count at a rail without INPUT_SAT");
        return -1;
    }
    if (nph == 3u) {
        ial = (2.0 * i[0] - i[1] - i[2]) / 3.0;
        ibe = (i[1] - i[2]) / sqrt(3.0);
    } else {
        ial = i[0];
        ibe = (i[0] + 2.0 * i[1]) / sqrt(3.0);
    }
    /* the count stands for the centre of its cell (calib.h: angle_half) */
    th = ldexp((double)(uint32_t)((((uint32_t)in->theta_cnt << c->angle_shift) + c->angle_half) *
                                  c->pole_pairs), -32) * 2.0 * 3.14159265358979323846;
    idr = (ial * cos(th) + ibe * sin(th)) * 32768.0;
    iqr = (-ial * sin(th) + ibe * cos(th)) * 32768.0;
    if (fabs(ial) * 32768.0 <= 32765.5 && fabs(ibe) * 32768.0 <= 32765.5 && fabs(idr) <= 32765.5 &&
        fabs(iqr) <= 32765.5 && !rail) {
        if (fabs(o->id_q15 - idr) > 2.0 || fabs(o->iq_q15 - iqr) > 2.0) {
            snprintf(why, len, "id, iq = %d, %d; double Clarke/Park %.2f, %.2f", o->id_q15,
                     o->iq_q15, idr, iqr);
            return -1;
        }
        if ((o->status & OBS_ST_INPUT_SAT) != 0u) {
            snprintf(why, len, "INPUT_SAT with every value in range (id %.1f, iq %.1f)", idr, iqr);
            return -1;
        }
    }
    /* beyond the Q15 range by more than the 2 LSB the fixed-point Clarke/Park may differ */
    if ((fabs(ial) * 32768.0 > 32770.5 || fabs(ibe) * 32768.0 > 32770.5 || fabs(idr) > 32770.5 ||
         fabs(iqr) > 32770.5) && (o->status & OBS_ST_INPUT_SAT) == 0u) {
        snprintf(why, len, "a current beyond full scale (alpha %.0f, beta %.0f, d %.0f, q %.0f) "
                 "without INPUT_SAT", ial * 32768.0, ibe * 32768.0, idr, iqr);
        return -1;
    }
    wlim = max_speed_radps / fs->wm * 2147483648.0;
    if (fabs((double)o->wm_q31) > wlim * (1.0 + 1e-5)) {
        snprintf(why, len, "|wm_q31| = %d beyond max_speed (%.0f)", o->wm_q31, wlim);
        return -1;
    }
    if (o->vx_q31 > c->vx_lim || o->vx_q31 < -c->vx_lim) {
        snprintf(why, len, "vx_q31 = %d beyond vx_lim %d", o->vx_q31, c->vx_lim);
        return -1;
    }
    for (k = 0; k < 11u; k++) {
        if (q[k] == INT32_MAX || q[k] == INT32_MIN) {
            snprintf(why, len, "output %u at a Q31 rail (%d)", k, q[k]);
            return -1;
        }
    }
    if ((uint32_t)((uint32_t)o->fzf_q31 + (uint32_t)o->fzr_q31) != (uint32_t)c->fz_sum) {
        snprintf(why, len, "Fzf + Fzr = %d + %d, want fz_sum %u (mod 2^32)", o->fzf_q31,
                 o->fzr_q31, (unsigned)c->fz_sum);
        return -1;
    }
    if (((o->status & OBS_ST_DIAG_ALL) != 0u) != ((o->status & OBS_ST_INVALID) != 0u)) {
        snprintf(why, len, "status 0x%08x: INVALID does not match the diag bits", (unsigned)o->status);
        return -1;
    }
    return 0;
}

#endif
