/* The observer core: docs/observer.md in fixed point. observer_step is one function with no
 * loop, no division and no call (the helpers of fixed.h and trig.h are inline: a call would
 * also make gcc keep a stack frame on every path), so that it stays within
 * its budget of instructions on a Cortex-M4 (docs/signals.md, "Cost"). The common path is the
 * straight line; every rare event (a rail, a jump, the PLL's start, a speed limit, the car not
 * moving forward) is one test on it and a detour aside, and the detours that occur in a drive
 * (the start, standstill, setting off, stopping) replace work rather than add it. Every
 * saturation is one fx_ssat16() or fx_ssat18() (SSAT on the target) whose sticky flag is
 * INPUT_SAT. Formats of every intermediate are in the comments; the constants, and their
 * formats, are in calib.h. */
#include <stddef.h>
#include "observer.h"
#include "trig.h"

/* The pairs fx_load2() and fx_store2() access as one LDRD / STRD: the second field is the word
 * after the first. */
#define WORD_AFTER(t, a, b) (offsetof(t, b) == (offsetof(t, a) + 4u))
typedef char word_pairs_adjacent[(WORD_AFTER(obs_lin_t, k1, k2) &&
                                 WORD_AFTER(obs_calib_t, tm_k_iq, tm_k_idiq) &&
                                 WORD_AFTER(obs_calib_t, w_free, w_still) &&
                                 WORD_AFTER(obs_calib_t, wm_shift, wm_gain) &&
                                 WORD_AFTER(obs_calib_t, fzf_k, fz_sum) &&
                                 WORD_AFTER(obs_calib_t, vx_k, vx_lim) &&
                                 WORD_AFTER(obs_output_t, tw_q31, tas_q31) &&
                                 WORD_AFTER(obs_output_t, vx_q31, status) &&
                                 WORD_AFTER(obs_state_t, theta_hat, jumps) &&
                                 WORD_AFTER(obs_state_t, e_lim, seed) &&
                                 WORD_AFTER(obs_state_t, tm_k[0], tm_k[1]) &&
                                 (offsetof(obs_output_t, fzf_q31) == OBS_OUTPUT_SPLIT)) ? 1 : -1];

#define PLL_RELOCK_JUMPS 8u          /* consecutive jumps that mean a re-referenced sensor */
#define INV_SQRT3_Q31 1239850262     /* 1/sqrt(3) * 2^31 */
#define INV_3_Q32 1431655765         /* 1/3 * 2^32 */
/* 2 INV_SQRT3_Q31 - 2^32: t + hi32(t BETA_K) = hi32(2 t INV_SQRT3_Q31) exactly, one SMMLA */
#define BETA_K ((int32_t)((2LL * INV_SQRT3_Q31) - 0x100000000LL))

/* obs_state_t.seed: the PLL starts on two samples (docs/observer.md step 2). */
#define SEED_LOCKED 0u               /* tracking */
#define SEED_SECOND 1u               /* the next sample gives the speed, theta_m2 - theta_m1 */
#define SEED_FIRST 2u                /* the next sample is the first: theta_hat = theta_m */

/* x limited to [-lim, lim]; a limited value sets `bit`. The limit is lim with x's sign, without
 * a branch (EOR and SUB of the sign mask). */
static inline int32_t limit_sym(int32_t x, uint32_t lim, uint32_t bit, uint32_t *st)
{
    int32_t y = x;
    if (RARE(fx_outside(x, lim))) {
        *st |= bit;
        y = fx_negate_if((int32_t)lim, fx_sign_mask(x));
    }
    return y;
}

/* An ADC count at a rail (0 or 2^adc_bits - 1) or beyond. A count beyond (a broken HAL: neither
 * the converter nor a recording can give one) is read as it is, a current beyond full scale
 * that the Q17 limits of i_alpha and i_beta then hold, so that a rail costs the flag and no
 * other work (docs/observer.md step 1). */
static inline bool adc_at_rail(const obs_calib_t *c, uint32_t cnt)
{
    return (cnt - 1u) >= c->adc_rail;
}

/* An ADC count as a Q17 current (4 i_q15), exact: cnt 2^(18 - adc_bits) + off, off = adc_off. */
static inline int32_t adc_q17(const obs_calib_t *c, uint32_t cnt, int32_t off)
{
    return fx_wrap_diff(cnt * c->adc_k, 0u) + off;
}

/* A closed form without a constant, (k1 tm + k2 x) / 2^30 (calib.h). */
static inline q31_t lin_eval(const obs_lin_t *l, q31_t tm, q31_t x)
{
    int32_t k1, k2;
    fx_load2(&l->k1, &l->k2, &k1, &k2);
    return q31_from_acc61(((int64_t)k2 * x) + ((int64_t)k1 * tm));
}

/* One ordinary PLL update with innovation e (|e| <= e_jump): xi += Ki e, w = xi + Kp e, both
 * limited to +-w_max, theta_hat += w. While |hi32(xi)| <= w_free neither limit can act
 * (|hi32(xi + Kp e) - hi32(xi)| <= hi32(pll_kp e_jump) + 1, calib.h), so one test stands for
 * both. An xi beyond a limit makes w that limit with no product: hi32(xi) is within +-w_max
 * before the update (reset, the seed and a jump's coast keep it so), so Ki e took it beyond,
 * e has the sign of the limit, and so has Kp e >= 0 (Kp >= 0): w = limit + hi32(Kp e) is at or
 * beyond it, and is limited to it. Returns w. */
static inline int32_t pll_track(obs_state_t *s, const obs_calib_t *c, int32_t e, int32_t w_free,
                                uint32_t *st)
{
    int32_t w;
    int64_t xi = s->xi + ((int64_t)c->pll_ki * e);
    if (RARE(fx_outside(fx_hi32(xi), (uint32_t)w_free))) {
        int32_t xh = fx_hi32(xi);
        if (fx_outside(xh, (uint32_t)c->w_max)) {   /* both at the limit */
            *st |= OBS_ST_SPEED_LIMIT;
            w = fx_negate_if(c->w_max, fx_sign_mask(xh));
            s->xi = (int64_t)w * 0x100000000LL;
        } else {
            s->xi = xi;
            /* w_max opaque here: else gcc computes 2 w_max for this test ahead of the one
             * above, an instruction on the path where both are at the limit */
            w = limit_sym(fx_hi32(xi + ((int64_t)c->pll_kp * e)), (uint32_t)fx_opaque(c->w_max),
                          OBS_ST_SPEED_LIMIT, st);
        }
    } else {
        s->xi = xi;
        w = fx_hi32(xi + ((int64_t)c->pll_kp * e));
    }
    return w;
}

/* The PLL's rare path (docs/observer.md step 2): one of the two samples of the start, or a
 * jump. While starting, e_lim is 0 and the prediction odd (theta_m never is), so that the next
 * sample comes here too, whatever its innovation. A jump leaves e_lim as it is: the next sample
 * within it tracks on the common path, which also ends the run of jumps (jumps = 0 there, in
 * the same STRD as theta_hat). Returns w, the speed of this sample; xi and theta_hat are left
 * as the next sample needs them. */
static inline int32_t pll_rare(obs_state_t *s, const obs_calib_t *c, uint32_t theta_m, int32_t e,
                               uint32_t *st)
{
    int32_t w;
    uint32_t seed = s->seed;
    if (seed == SEED_SECOND) {   /* the speed is the step since the first sample, theta_hat - 1 */
        w = fx_wrap_diff((uint32_t)e + 1u, 0u);
        if (fx_outside(w, c->angle_k)) {
            w = limit_sym(w, (uint32_t)c->w_max, OBS_ST_SPEED_LIMIT, st);
        } else {
            w = 0;   /* one count or none: sensor jitter, not a speed */
        }
        s->xi = (int64_t)w * 0x100000000LL;
        s->theta_hat = theta_m + (uint32_t)w;
        fx_store2((int32_t *)&s->e_lim, (int32_t *)&s->seed, (int32_t)c->e_jump,
                  (int32_t)SEED_LOCKED);
    } else if (seed == SEED_FIRST) {   /* after a reset (xi = 0): theta_hat = theta_m + 2^-32 turn */
        w = 0;
        s->theta_hat = theta_m + 1u;
        s->seed = SEED_SECOND;
    } else {   /* a jump: coast (xi is within its limits); the 8th in a row re-locks */
        *st |= OBS_ST_ANGLE_JUMP;
        w = fx_hi32(s->xi);
        s->jumps++;
        if (s->jumps >= PLL_RELOCK_JUMPS) {   /* this sample is the first of a start */
            s->jumps = 0u;
            s->e_lim = 0u;
            s->theta_hat = theta_m + 1u;
            s->seed = SEED_SECOND;
        } else {
            s->theta_hat = (s->theta_hat + (uint32_t)w) | 1u;   /* predicts on, odd */
        }
    }
    return w;
}

/* vx after a sample moving backwards (vx < 0 before it; docs/observer.md step 4): rolling
 * resistance reversed, the stop and the limit, tested as one: hi32 not in [-lim, -1]. */
static inline int64_t vx_backward(const obs_calib_t *c, int64_t vx, q31_t acf, uint32_t *st)
{
    int32_t k, lim, hi, back;
    int64_t vx_next;
    fx_load2(&c->vx_k, &c->vx_lim, &k, &lim);
    vx_next = vx + ((int64_t)k * (acf + (2 * c->ax_r1)));
    hi = fx_hi32(vx_next);
    back = -1 - hi;   /* in [0, lim) while still moving backwards within the limit */
    if (RARE((uint32_t)back >= (uint32_t)lim)) {   /* not in [-lim, -1] */
        if (hi >= 0) {
            vx_next = 0;   /* the car stops; it does not reverse through zero in one step */
            *st |= OBS_ST_STANDSTILL;
        } else {
            vx_next = -(int64_t)lim * 0x100000000LL;
            *st |= OBS_ST_VX_LIMIT;
        }
    }
    return vx_next;
}

/* vx after a sample moving forward (vx > 0 before it): the stop, and the limit. */
static inline int64_t vx_forward(const obs_calib_t *c, int64_t vx, q31_t acf, uint32_t *st)
{
    int64_t vx_next = vx + ((int64_t)c->vx_k * acf);
    int32_t hi = fx_hi32(vx_next);
    if (RARE(((uint32_t)hi - 1u) >= (uint32_t)c->vx_lim)) {   /* not in [1, lim] */
        if (hi > 0) {   /* first: beyond the envelope it is every sample */
            vx_next = (int64_t)c->vx_lim * 0x100000000LL;
            *st |= OBS_ST_VX_LIMIT;
        } else if (hi < 0) {
            vx_next = 0;   /* the car stops; it does not reverse through zero in one step */
            *st |= OBS_ST_STANDSTILL;
        } else if (vx_next == 0) {
            *st |= OBS_ST_STANDSTILL;
        } else {
            /* below one LSB of vx_q31, still moving */
        }
    }
    return vx_next;
}

void observer_reset(obs_state_t *s)
{
    s->xi = 0;
    s->vx = 0;
    s->e_lim = 0u;         /* every sample takes the rare path until the PLL has started */
    s->theta_hat = 1u;     /* odd: theta_m - theta_hat is never 0 */
    s->jumps = 0u;
    s->seed = SEED_FIRST;
}

void observer_init(obs_state_t *s, const obs_calib_t *c)
{
    /* The calibration a refused init points at: no caller can pass it, so step refuses. Never
     * read; not const, so that its zero bytes are RAM (.bss), not flash. */
    static obs_calib_t refused;
    observer_set_calib(s, (c != NULL) ? c : &refused);
    observer_reset(s);
}

/* The torque's factors go back to the calibration's: the block's start hands the flux
 * estimator's and the flux map's factor of iq in again (pwm_task.c slot_start). */
void observer_set_calib(obs_state_t *s, const obs_calib_t *c)
{
    s->calib = c;
    s->tm_k[1] = c->tm_k_idiq;
    s->tm_k[0] = c->tm_k_iq;
}

/* observer_step with a calibration init accepted. One body of about 130 lines, longer than the
 * project's ~100 on purpose: it is the interrupt's instruction budget (<= 162 with the call,
 * make bench-target), laid out by hand stage by stage (the numbered comments); its helpers
 * are static inline, so that no stage costs a call. */
static inline void step(obs_state_t *s, const obs_calib_t *c, const obs_sample_t *in, obs_output_t *out)
{
    fx_sat_t sat;
    uint32_t st = 0u, ca, cb, theta_m;
    int32_t a4, b4, t2, i_alpha4, i_beta4, neg_alpha4, iq_q30, idiq_q30, e, w, adc_off, vx_hi;
    int32_t w_free, w_still;
    q31_t sin_e, cos_e, id, iq, tm, wm, w2, acf, fx, fzf, k1, k2;
    int64_t vx, vx_next;

    /* 1. Currents as Q17 (4 i_q15), exact. Clarke (1), amplitude-invariant, in Q17: i_beta =
     * hi32(2 t2 * INV_SQRT3_Q31) for t2 = 4 (ia + 2 ib) or 4 (ib - ic), truncated (one SMMLA by
     * BETA_K, which holds the factor 2); i_alpha of
     * three currents likewise, by INV_3_Q32; i_alpha and i_beta limited to [-2^17, 2^17). A
     * count beyond the range is |i| < 2^26: no sum or product below can overflow. The
     * zero-sequence current is not the observer's: the diagnosis checks the same sum
     * (OBS_ST_FAULT_ISUM, docs/faults.md). */
    ca = fx_sat_clear(&sat, in->ia_cnt);
    cb = in->ib_cnt;
    if (RARE(adc_at_rail(c, ca) || adc_at_rail(c, cb))) {
        st = (uint32_t)fx_opaque((int32_t)OBS_ST_INPUT_SAT);   /* a branch, not an IT block */
    }
    adc_off = c->adc_off;
    a4 = adc_q17(c, ca, adc_off);
    b4 = fx_opaque(adc_q17(c, cb, adc_off));
    if (in->three_phase != 0u) {   /* i_alpha = (2 ia - ib - ic)/3 */
        uint32_t cc = in->ic_cnt;
        int32_t c4, alpha3;
        if (RARE(adc_at_rail(c, cc))) {
            st = (uint32_t)fx_opaque((int32_t)OBS_ST_INPUT_SAT);   /* the only bit st holds yet */
        }
        c4 = adc_q17(c, cc, adc_off);
        alpha3 = (2 * a4) - (b4 + c4);   /* 3 i_alpha */
        i_alpha4 = fx_ssat18(fx_hi32((int64_t)alpha3 * INV_3_Q32), &sat);
        t2 = b4 - c4;
    } else {   /* i_alpha = ia: limited only for a count beyond the converter's range */
        i_alpha4 = fx_ssat18(a4, &sat);
        /* opaque: else gcc keeps st apart from the MSR's zero, +2 on every path */
        t2 = fx_opaque(a4 + (2 * b4));
    }
    i_beta4 = fx_ssat18(fx_mla_hi32(t2, t2, BETA_K), &sat);

    /* Angles in turn32 (2^32 = one turn), a count read as the centre of its cell; theta_e =
     * (P/2) theta_m wraps in the product. Park: Q17 current * Q30 trig = Q47, so the rounded
     * high word is Q15; |sum| < 2^49. */
    theta_m = ((uint32_t)in->theta_cnt * c->angle_k) + c->angle_half;
    trig_sincos_q30(theta_m * c->pole_pairs, &sin_e, &cos_e);
    id = fx_ssat16(fx_hi32_round(((int64_t)i_alpha4 * cos_e) + ((int64_t)i_beta4 * sin_e)), &sat);
    neg_alpha4 = fx_opaque(-i_alpha4);
    iq = fx_ssat16(fx_hi32_round(((int64_t)i_beta4 * cos_e) + ((int64_t)neg_alpha4 * sin_e)), &sat);
    out->id_q15 = (q15_t)id;
    out->iq_q15 = (q15_t)iq;

    /* Tm (6) from the exact Q30 products iq 2^15 and id iq, Q31 factors (the state's: the
     * calibration's, or the block's factor of iq from the flux estimate and the flux map). */
    iq_q30 = iq * 32768;
    idiq_q30 = id * iq;
    fx_load2(&s->tm_k[0], &s->tm_k[1], &k1, &k2);
    tm = q31_from_acc61(((int64_t)k1 * iq_q30) + ((int64_t)k2 * idiq_q30));

    /* 2. Speed: the type-2 PLL on theta_m, in turn32 (angle) and turn32 per sample (speed). */
    fx_load2(&c->w_free, &c->w_still, &w_free, &w_still);
    e = fx_wrap_diff(theta_m, s->theta_hat);
    if (!RARE(fx_outside(e, s->e_lim))) {
        uint32_t theta_next;
        w = pll_track(s, c, fx_opaque(e), w_free, &st);   /* fx_opaque: see fixed.h */
        theta_next = s->theta_hat + (uint32_t)w;
        fx_store2((int32_t *)&s->theta_hat, (int32_t *)&s->jumps, (int32_t)theta_next, 0);
    } else {
        w = pll_rare(s, c, theta_m, e, &st);
    }

    /* Output speed, Q31 of FS(wm), and W = wm |wm|, Q30 of FS(wm)^2 (|wm| with the sign of w,
     * which is wm's; |wm| < 2^31 by the calibration); inside the standstill gate both are 0
     * (angle-LSB jitter). ww = wm / G has the same Q31 value: FS(ww) = FS(wm) / G. */
    wm = 0;
    w2 = 0;
    if (fx_outside(w, (uint32_t)w_still)) {
        int32_t sh, gain, w_scaled;
        uint32_t pre;
        fx_load2((const int32_t *)&c->wm_shift, &c->wm_gain, &sh, &gain);
        pre = (uint32_t)1u << (uint32_t)sh;
        w_scaled = w * (int32_t)pre;
        wm = fx_opaque(q31_from_acc61((int64_t)w_scaled * gain));
        w2 = fx_hi32((int64_t)wm * fx_negate_if(wm, fx_sign_mask(w)));
    }
    w2 = fx_opaque(w2);
    out->tm_q31 = tm;
    out->wm_q31 = wm;

    /* 3. Closed forms: a_cf (24), dwm (18) = (G/Rw) a_cf, whose Q31 value is a_cf's (FS(dwm) =
     * (G/Rw) FS(ax)), Tw (12), Tas (19), Fx (20) from Tm and a_cf, Fzf (21) from Fx, Fzr (22) =
     * m g cos(phi) - Fzf. */
    fx_load2(&c->lin[OBS_LIN_AX].k1, &c->lin[OBS_LIN_AX].k2, &k1, &k2);
    acf = fx_opaque(q31_from_acc61(c->acf_k0 + ((int64_t)k1 * tm) + ((int64_t)k2 * w2)));
    out->ww_q31 = wm;
    out->dwm_q31 = acf;
    fx_store2(&out->tw_q31, &out->tas_q31, lin_eval(&c->lin[OBS_LIN_TW], tm, acf),
              lin_eval(&c->lin[OBS_LIN_TAS], tm, acf));
    fx = lin_eval(&c->lin[OBS_LIN_FX], tm, acf);
    fx_load2(&c->fzf_k, (const int32_t *)&c->fz_sum, &k1, &k2);
    fzf = q31_from_acc61(c->fzf_k0 + ((int64_t)k1 * fx));
    out->fx_q31 = fx;
    out->fzf_q31 = fzf;
    out->fzr_q31 = fx_wrap_diff((uint32_t)k2, (uint32_t)fzf);
    out->ax_q31 = acf;

    /* 4. vx = sum of ax Ts, exact in 64 bits, where ax is a_cf shaped by the standstill rule
     * (the FS of ax covers every case). Straight path: moving forward and staying so inside
     * the envelope. At rest: held while |a_free| <= r0, else it starts with a_free -+ r0 (a
     * step of at least vx_k, below vx_k 2^31: never 0, never beyond vx_lim). */
    vx = s->vx;
    if (RARE(fx_hi32(vx) <= 0)) {
        if (vx == 0) {
            int32_t a_free = acf + c->ax_r1;
            vx_next = 0;
            if (RARE(fx_outside(a_free, (uint32_t)c->ax_r0))) {
                vx_next = (int64_t)c->vx_k * (a_free - fx_negate_if(c->ax_r0, fx_sign_mask(a_free)));
            } else {
                st |= OBS_ST_STANDSTILL;
            }
        } else if (vx > 0) {   /* below one LSB of vx_q31 */
            vx_next = vx_forward(c, vx, acf, &st);
        } else {
            vx_next = vx_backward(c, vx, acf, &st);
        }
    } else {
        vx_next = vx_forward(c, vx, acf, &st);
    }
    s->vx = vx_next;
    vx_hi = fx_hi32(vx_next);
    st |= fx_sat_occurred(&sat);
    fx_store2(&out->vx_q31, (int32_t *)&out->status, vx_hi, (int32_t)st);
}

void observer_step(obs_state_t *s, const obs_calib_t *c, const obs_sample_t *in, obs_output_t *out)
{
    if (c == s->calib) {
        step(s, c, in, out);
    } else {   /* field by field: a struct copy would be a memset call, a loop (make wcet) */
        out->id_q15 = 0;
        out->iq_q15 = 0;
        out->tm_q31 = 0;
        out->wm_q31 = 0;
        out->ww_q31 = 0;
        out->dwm_q31 = 0;
        out->tw_q31 = 0;
        out->tas_q31 = 0;
        out->fx_q31 = 0;
        out->fzf_q31 = 0;
        out->fzr_q31 = 0;
        out->ax_q31 = 0;
        out->vx_q31 = 0;
        out->status = OBS_ST_CALIB_INVALID;
        out->mass_q31 = 0;      /* the estimators' fields too: nothing of a refused */
        out->grade_q31 = 0;     /* calibration is published */
        out->fbrake_q31 = 0;
        out->flux_q31 = 0;
        out->magnet_q31 = 0;
    }
}
