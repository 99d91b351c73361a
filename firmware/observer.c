/* The observer core: docs/observer.md in fixed point. observer_step is one straight function
 * with no loop, no division and no call (the helpers of fixed.h and trig.h are inline), so that
 * it stays within its budget of instructions on a Cortex-M4 (docs/signals.md, "Cost"). The
 * rare events (a rail, a saturation, a jump, a limit) take short detours; the common path
 * has no branch taken but the direction of motion. Formats of every intermediate are in the
 * comments; the constants, and their formats, are in calib.h. */
#include <stddef.h>
#include "observer.h"
#include "crc32.h"
#include "trig.h"

/* The CRC covers the bytes before crc32, so there must be no padding among them: the sum of
 * the member sizes is the offset of crc32 (a negative array size stops the build otherwise). */
typedef char calib_has_no_padding[(offsetof(obs_calib_t, crc32) ==
                                   2u * 4u + 2u * 8u + OBS_LIN_N * 8u + 25u * 4u &&
                                   sizeof(obs_lin_t) == 8u) ? 1 : -1];

/* RARE(cond): the condition of a rare event (a rail, a limit, a jump), so that gcc lays the
 * common path out straight and the event's work aside. */
#if defined(__GNUC__)
#define RARE(cond) (__builtin_expect((cond) ? 1L : 0L, 0L) != 0L)
#else
#define RARE(cond) (cond)
#endif

#define PLL_RELOCK_JUMPS 8u          /* consecutive jumps that mean a re-referenced sensor */
#define ADC_MID_Q15 32768            /* mid-scale count shifted to 16 bits: 0 A */
#define INV_SQRT3_Q31 1239850262     /* 1/sqrt(3) * 2^31 */
#define INV_3_Q32 1431655765         /* 1/3 * 2^32 */

/* An ADC count in Q15 of the current full scale. A count at a rail sets INPUT_SAT; one above
 * the converter's range is read as the top rail. */
static inline int32_t adc_q15(const obs_calib_t *c, uint32_t cnt, uint32_t *st)
{
    uint32_t k = cnt, scaled;
    if (RARE((k - 1u) >= c->adc_rail)) {
        *st |= OBS_ST_INPUT_SAT;
        if (k != 0u) {
            k = c->adc_rail + 1u;
        }
    }
    scaled = k << c->adc_shift;
    return (int32_t)scaled - ADC_MID_Q15;
}

/* x limited to Q15; a limited value sets INPUT_SAT. (Kept as int32_t: a q15_t here would
 * cost a sign extension before every later product.) */
static inline int32_t limit_q15(int32_t x, uint32_t *st)
{
    int32_t y = q15_sat(x);
    if (RARE(y != x)) {
        *st |= OBS_ST_INPUT_SAT;
    }
    return y;
}

/* x limited to [-lim, lim]; a limited value sets `bit`. */
static inline int32_t limit_sym(int32_t x, uint32_t lim, uint32_t bit, uint32_t *st)
{
    int32_t y = x;
    if (RARE(fx_outside(x, lim))) {
        *st |= bit;
        y = (x < 0) ? -(int32_t)lim : (int32_t)lim;
    }
    return y;
}

/* A closed form without a constant, (k1 tm + k2 x) / 2^30 (calib.h). */
static inline q31_t lin_eval(const obs_lin_t *l, q31_t tm, q31_t x)
{
    return q31_from_acc61(((int64_t)l->k1 * tm) + ((int64_t)l->k2 * x));
}

void observer_reset(obs_state_t *s)
{
    s->xi = 0;
    s->vx = 0;
    s->theta_hat = 0;
    s->jumps = 0;
    s->locked = 0;
}

void observer_init(obs_state_t *s, const obs_calib_t *c)
{
    /* The calibration a refused init points at: no caller can pass it, so step refuses. */
    static const obs_calib_t refused;
    s->calib = &refused;
    if ((c != NULL) && (c->version == OBS_CALIB_VERSION) &&
        (c->size == (uint32_t)sizeof(obs_calib_t)) &&
        (c->crc32 == crc32_ieee(c, (uint32_t)offsetof(obs_calib_t, crc32)))) {
        s->calib = c;
    }
    observer_reset(s);
}

/* observer_step with a calibration init accepted. */
static inline void step(obs_state_t *s, const obs_calib_t *c, const obs_sample_t *in, obs_output_t *out)
{
    uint32_t st = 0;
    int32_t ia, ib, i_alpha, i_beta, e, w_hat, ax;
    uint32_t theta_m, moving, pre;
    q31_t sin_e, cos_e, id, iq, tm, wm, w, acf, fx, fzf;
    int32_t sum, iq_q30, idiq_q30, w_scaled;
    int64_t xi, vx, vx_next;

    /* 1. Currents, Q15 of the current full scale. Clarke (1), amplitude-invariant, rounded
     * half up; the sums stay within 2^19, so the products with the Q31/Q32 constants fit. */
    ia = adc_q15(c, in->ia_cnt, &st);
    ib = adc_q15(c, in->ib_cnt, &st);
    if (in->three_phase != 0u) {   /* i_alpha = (2 ia - ib - ic)/3 = ia - i0 */
        int32_t ic = adc_q15(c, in->ic_cnt, &st);
        int32_t i0;
        sum = ia + ib + ic;
        i0 = fx_hi32_round((int64_t)sum * INV_3_Q32);
        i_alpha = limit_q15(ia - i0, &st);
        sum = fx_opaque(2 * (ib - ic));
        i_beta = limit_q15(fx_hi32_round((int64_t)sum * INV_SQRT3_Q31), &st);
        if (RARE(fx_outside(i0, (uint32_t)c->i0_lim_q15))) {
            st |= OBS_ST_I0_NONZERO;
        }
    } else {
        i_alpha = ia;
        sum = fx_opaque((2 * ia) + (4 * ib));
        i_beta = limit_q15(fx_hi32_round((int64_t)sum * INV_SQRT3_Q31), &st);
    }

    /* Angles in turn32 (2^32 = one turn): theta_e = (P/2) theta_m wraps in the product. Park:
     * Q17 current * Q30 trig = Q47, so the rounded high word is Q15; |sum| < 2^49. */
    theta_m = (uint32_t)in->theta_cnt << c->angle_shift;
    trig_sincos_q30(theta_m * c->pole_pairs, &sin_e, &cos_e);
    i_alpha *= 4;
    i_beta *= 4;
    id = limit_q15(fx_hi32_round(((int64_t)i_alpha * cos_e) + ((int64_t)i_beta * sin_e)), &st);
    i_alpha = fx_opaque(-i_alpha);
    iq = limit_q15(fx_hi32_round(((int64_t)i_beta * cos_e) + ((int64_t)i_alpha * sin_e)), &st);
    out->id_q15 = (q15_t)id;
    out->iq_q15 = (q15_t)iq;

    /* Tm (6) from the exact Q30 products iq 2^15 and id iq, Q31 factors. */
    iq_q30 = iq * 32768;
    idiq_q30 = id * iq;
    tm = q31_from_acc61(((int64_t)c->tm_k_iq * iq_q30) + ((int64_t)c->tm_k_idiq * idiq_q30));
    out->tm_q31 = tm;

    /* 2. Speed: the type-2 PLL on theta_m, in turn32 (angle) and turn32 per sample (speed).
     * A jump coasts with e = 0 (fx_opaque: see fixed.h). */
    if (RARE(s->locked == 0u)) {
        s->locked = 1u;
        s->theta_hat = theta_m;
        s->xi = 0;
    }
    e = fx_wrap_diff(theta_m, s->theta_hat);
    if (RARE(fx_outside(e, c->e_jump))) {
        st |= OBS_ST_ANGLE_JUMP;
        e = 0;
        s->jumps++;
        if (s->jumps >= PLL_RELOCK_JUMPS) {
            s->theta_hat = theta_m;   /* re-lock: the sensor was re-referenced */
            s->jumps = 0;
        }
    } else {
        s->jumps = 0;
    }
    e = fx_opaque(e);
    xi = s->xi + ((int64_t)c->pll_ki * e);
    if (RARE(fx_outside(fx_hi32(xi), (uint32_t)c->w_max))) {
        xi = (int64_t)limit_sym(fx_hi32(xi), (uint32_t)c->w_max, OBS_ST_SPEED_LIMIT, &st) *
             0x100000000LL;
    }
    s->xi = xi;
    w_hat = limit_sym(fx_hi32(xi + ((int64_t)c->pll_kp * e)), (uint32_t)c->w_max,
                      OBS_ST_SPEED_LIMIT, &st);
    s->theta_hat += (uint32_t)w_hat;

    /* Output speed, Q31 of FS(wm); inside the standstill gate it reads 0 (angle-LSB jitter). */
    pre = 1u << c->wm_shift;
    w_scaled = w_hat * (int32_t)pre;
    wm = q31_from_acc61((int64_t)w_scaled * c->wm_gain);
    if (!fx_outside(w_hat, (uint32_t)c->w_still)) {
        wm = 0;
    }
    wm = fx_opaque(wm);
    out->wm_q31 = wm;
    /* W = wm |wm|, Q30 of FS(wm)^2; |wm| taken with the sign of w_hat, which is wm's (or wm is
     * 0), and |wm| < 2^31 by the calibration. */
    w = fx_opaque(fx_hi32((int64_t)wm * fx_negate_if(wm, fx_sign_mask(w_hat))));
    out->ww_q31 = q31_from_acc61((int64_t)c->ww_k * wm);

    /* 3. Closed forms: a_cf (24), then dwm (18), Tw (12), Tas (19), Fx (20) from Tm and a_cf,
     * Fzf (21) from Fx, Fzr (22) = m g cos(phi) - Fzf. */
    acf = fx_opaque(q31_from_acc61(c->acf_k0 + ((int64_t)c->lin[OBS_LIN_AX].k1 * tm) +
                                   ((int64_t)c->lin[OBS_LIN_AX].k2 * w)));
    out->dwm_q31 = q31_from_acc61((int64_t)c->dwm_k * acf);
    out->tw_q31 = lin_eval(&c->lin[OBS_LIN_TW], tm, acf);
    out->tas_q31 = lin_eval(&c->lin[OBS_LIN_TAS], tm, acf);
    fx = lin_eval(&c->lin[OBS_LIN_FX], tm, acf);
    out->fx_q31 = fx;
    fzf = q31_from_acc61(c->fzf_k0 + ((int64_t)c->fzf_k * fx));
    out->fzf_q31 = fzf;
    out->fzr_q31 = fx_wrap_diff(c->fz_sum, (uint32_t)fzf);

    /* 4. vx = sum of ax Ts, exact in 64 bits, where ax is a_cf shaped by the standstill rule
     * (the FS of ax covers every case below). The ax output stays a_cf (docs/observer.md). */
    vx = s->vx;
    moving = 1u;
    if (vx > 0) {
        ax = acf;
    } else if (vx < 0) {
        ax = acf + (2 * c->ax_r1);   /* rolling resistance now opposes backward motion */
    } else {
        int32_t a_free = acf + c->ax_r1;
        int32_t r0 = c->ax_r0;
        ax = a_free - ((a_free > r0) ? r0 : ((a_free < -r0) ? -r0 : a_free));
        moving = 0u;
    }
    vx_next = vx + ((int64_t)c->vx_k * ax);
    if (RARE((moving != 0u) && ((fx_hi32(vx_next) < 0) != (fx_hi32(vx) < 0)))) {
        vx_next = 0;   /* the car stops; it does not reverse through zero in one step */
    }
    if (RARE(fx_outside(fx_hi32(vx_next), (uint32_t)c->vx_lim))) {
        vx_next = (int64_t)limit_sym(fx_hi32(vx_next), (uint32_t)c->vx_lim, OBS_ST_VX_LIMIT, &st) *
                  0x100000000LL;
    }
    if (RARE(vx_next == 0)) {
        st |= OBS_ST_STANDSTILL;
    }
    s->vx = vx_next;
    out->ax_q31 = acf;
    out->vx_q31 = fx_hi32(vx_next);
    out->status = st;
}

void observer_step(obs_state_t *s, const obs_calib_t *c, const obs_sample_t *in, obs_output_t *out)
{
    if (c == s->calib) {
        step(s, c, in, out);
    } else {
        static const obs_output_t zero;
        *out = zero;
        out->status = OBS_ST_CALIB_INVALID;
    }
}
