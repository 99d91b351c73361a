/* The tyre's slip (estimator.h est_slip_t, docs/estimator.md): the car's speed and travel from
 * the wheel's at the slip the tyre's curve gives for its force (slip_factor, slip_speed), the
 * tyre's force as the driveline passes it on (tyre_force), the wheel's acceleration from the
 * rotor's travel (wheel_accel), and a launch's spin: the rotating parts' balance while the wheel
 * runs ahead of the car (est_slip_block, est_spin_on). Only with a tyre model (slip_k != 0). */
#include "est_internal.h"

/* The tyre's slip (Q30) above which mass and grade do not learn, and a launch's spin goes on
 * coasting (est_vx.c): near the tyre's peak the slip follows the force ever more steeply
 * (ds/dr = (peak / C) / (1 - r^2), r = Ft / (peak Fz)), so the car's speed is only as good as
 * Ft and Fz there. 1/16 = 6.25 %: r = 0.73 at C 15, where 1 % of r is 0.1 % of the speed. */
#define EST_SLIP_LEARN 0x04000000

/* The driven axle's load for the slip is at the mass low-passed by 2^-11 per block (about 2 s
 * at 1 kHz; est_slip_load). */
#define EST_SLIP_MASS_SH 11u

/* A launch's spin goes on while the wheel runs more than 2^-4 = 1/16 ahead of the model. */
#define EST_SPIN_AHEAD_SH 4u

#define SLIP_Q15_SH 15u          /* r = Ft / (peak Fz) and Tb / (tau + Tb): Q15 */
#define SLIP_ONE_Q15 32768u      /* 1 in Q15 */
#define SLIP_ATANH_SH 9u         /* r (Q15) to the atanh table's 64 steps */
#define SLIP_ATANH_MASK 511u     /* 2^SLIP_ATANH_SH - 1: r's place within its step */

/* The tyre's slip at the last block's driven tyre force Ft and axle load Fz (est_slip_t ft,
 * fz), and from it the car's speed over the wheel's, *f, and the wheel's over the car's, *fi
 * (Q30). The params' tyre mu = peak tanh(C slip / peak) gives the slip s = (peak / C)
 * atanh(Ft / (peak Fz)), and the slip ratio (vw - vx) / max(vw, vx) vx = vw (1 - s) driving,
 * vw / (1 + s) braking (s < 0); the other way round 1 / (1 - s) = 1 + s + s^2 (s^3 left out:
 * 0.2 % at 12 %), 1 + s. Beyond 63/64 of the peak the curve is too steep to invert: its last
 * entry, s = 0.16 at C 15 and peak 1, is kept. One division (32 bits). Returns |s| (Q30). */
#if defined(__GNUC__)
__attribute__((noinline))   /* its frame apart from the block's (each <= 128 B) */
#endif
static int32_t slip_factor(const est_slip_t *t, const obs_est_calib_t *c, int32_t *f, int32_t *fi,
                           uint32_t *r_q15)
{
    /* atanh(i / 64) in Q12, i = 0 .. 63 */
    static const int16_t atanh_q12[64] = {
        0, 64, 128, 192, 256, 321, 385, 450,
        515, 580, 645, 711, 777, 844, 911, 978,
        1046, 1115, 1184, 1254, 1324, 1396, 1468, 1541,
        1615, 1690, 1766, 1843, 1922, 2001, 2083, 2165,
        2250, 2336, 2424, 2515, 2607, 2702, 2799, 2900,
        3003, 3110, 3220, 3335, 3454, 3578, 3707, 3843,
        3985, 4136, 4295, 4465, 4646, 4842, 5055, 5288,
        5546, 5837, 6169, 6559, 7033, 7638, 8485, 9921
    };
    uint32_t a = (uint32_t)q31_abs_sat(t->ft);
    uint32_t p = (uint32_t)q31_sat((int64_t)est_mulk(t->fz, c->slip_pk));
    uint32_t r = SLIP_ONE_Q15 - 1u, i, sh = 8u;
    int32_t at, sl, sq;
    if (t->fz <= 0) {
        p = 0u;
        a = 0u;              /* no load known yet (reset) or none: no slip to read */
    }
    if (p > 0x00FFFFFFu) {
        sh = 16u;            /* beyond 65 kN on an axle: both in 256 N so that a 2^15 fits */
    }
    a >>= sh;
    p >>= sh;
    if (a == 0u) {
        r = 0u;
    } else if (a < p) {
        r = (a * SLIP_ONE_Q15) / p;   /* Q15 */
    } else {
        /* at or beyond the peak */
    }
    i = r >> SLIP_ATANH_SH;
    if (i >= 63u) {
        at = atanh_q12[63];
    } else {
        int32_t lo = atanh_q12[i], hi = atanh_q12[i + 1u];
        uint32_t du = (uint32_t)hi - (uint32_t)lo;   /* hi > lo >= 0 */
        uint32_t step = (du * (r & SLIP_ATANH_MASK)) >> SLIP_ATANH_SH;
        at = lo + (int32_t)step;
    }
    sl = est_mulk(at, c->slip_k);
    sq = fx_mul_asr_sat(sl, sl, EST_Q30_SH);
    if (t->ft >= 0) {
        *f = EST_ONE_Q30 - sl;
        *fi = EST_ONE_Q30 + sl + sq;
    } else {
        *f = EST_ONE_Q30 + sl + sq;
        *fi = EST_ONE_Q30 - sl;
    }
    *r_q15 = r;
    return sl;
}

/* The driven tyre's force, as the driveline passes it on: the rotating parts (delta-m) turn
 * with the wheel, dm a_w = Fd - Ft, and the tyre's force follows the slip, dFt/dt = k ds/dt
 * with k = C Fz (1 - r^2) the curve's slope, ds/dt = ((1 - s) a_w - a) / vw. Its steady state
 * is Ft = Fd - dm a / (1 - s) (target: the model's acceleration times fi), reached with the
 * time constant tau = dm v fi^2 / k: 0.4 s at 14 m/s near the peak (r = 0.94), so that when
 * the torque drops the wheel's inertia holds the force up while the slip collapses. Implicit
 * Euler (stable at any tau): Ft += (target - Ft) Tb / (tau + Tb). One division (32 bits). */
#if defined(__GNUC__)
__attribute__((noinline))   /* its frame apart from the block's (each <= 128 B) */
#endif
static void tyre_force(est_slip_t *t, const obs_est_calib_t *c, int32_t target, int32_t v)
{
    int32_t fi = t->wheel;
    uint32_t r_q15 = t->r_slip;
    /* 1 - r^2 (Q15), at least its value at 63/64 of the peak (slip_factor's last), so that a
     * force at the peak can move */
    uint32_t one_r2 = SLIP_ONE_Q15 - ((r_q15 * r_q15) >> SLIP_Q15_SH);
    /* Q8 N s: Tb k (at most 256 N s, so that a 2^15 of it fits) and dm v fi^2 (v >= 0) */
    int32_t tbk, dmv = fx_mul_asr_sat(fx_mul_asr_sat(fx_mul_asr_sat(c->dm, v, EST_V_SH), fi,
                                                     EST_Q30_SH), fi, EST_Q30_SH);
    uint32_t g = SLIP_ONE_Q15;   /* Q15: Tb / (tau + Tb) */
    if (one_r2 < 1016u) {
        one_r2 = 1016u;
    }
    tbk = fx_clamp32(fx_mul_asr_sat(est_mulk(t->fz, c->slip_tbc), (int32_t)one_r2, SLIP_Q15_SH),
                     0, 0xFFFF);
    dmv = fx_clamp32(dmv, 0, 0x7FFF0000);
    if ((tbk + dmv) > 0) {
        uint32_t tb = (uint32_t)tbk;
        g = (tb * SLIP_ONE_Q15) / (tb + (uint32_t)dmv);   /* 32 bits: below 2^31 + 2^16 */
    }
    t->ft = q31_sat((int64_t)t->ft + fx_asr64((int64_t)(target - t->ft) * (int32_t)g, SLIP_Q15_SH));
}

/* The car's speed and travel (V, turn32) from the wheel's, at the slip of the last block's tyre
 * force (slip_factor); t->wheel and t->r_slip for tyre_force. Near the tyre's peak (slip beyond
 * EST_SLIP_LEARN) and brake_hold_s after it (the slip's transient), mass and grade wait
 * (tyre_hold), and a batch start running is over with what it has: started again it would
 * begin mid-drive, on a smooth change of the torque where its mass is poorly told apart from
 * the grade, and the slip's error there (1-2 cm/s) read the mass at a bound
 * (estimator_tyre_slip's bench: 2900 kg at 20 m/s). The RLS learns on. */
static void slip_speed(est_state_t *s, const obs_est_calib_t *c, int32_t *vm, int64_t *dth)
{
    est_slip_t *t = &s->slip;
    int32_t f;
    int32_t sl = slip_factor(t, c, &f, &t->wheel, &t->r_slip);
    t->steep = 0u;
    if (sl > EST_SLIP_LEARN) {
        t->steep = 1u;
        t->tyre_hold = c->hold_blocks;
    } else if (t->tyre_hold > 0u) {
        t->tyre_hold--;
    } else {
        /* grip */
    }
    if ((t->tyre_hold > 0u) && (s->batch.phase == 1u)) {
        s->batch.phase = 2u;
    }
    *vm = fx_mul_asr_sat(*vm, f, EST_Q30_SH);
    *dth = fx_asr64(*dth * f, EST_Q30_SH);
}

/* The wheel's acceleration (A) from the rotor's travel dth (turn32) of this block: the travel
 * over the last EST_AW_WIN blocks less that over the EST_AW_WIN before, two exact means of the
 * speed EST_AW_WIN blocks apart (a count is 75 um of road at the defaults: 0.2 m/s^2 rms with
 * 16 blocks of 1 ms, the estimate lagging 16 ms). */
static int32_t wheel_accel(est_slip_t *t, const obs_est_calib_t *c, int64_t dth)
{
    uint32_t at = t->aw_at, mid = (at + EST_AW_WIN) & ((2u * EST_AW_WIN) - 1u);
    t->aw_s0 += t->aw_ring[mid] - t->aw_ring[at];
    t->aw_s1 += dth - t->aw_ring[mid];
    t->aw_ring[at] = dth;
    t->aw_at = (at + 1u) & ((2u * EST_AW_WIN) - 1u);
    return est_mulk64(t->aw_s1 - t->aw_s0, c->aw_th);
}

/* The tyre's slip: the car's speed and travel are the wheel's less it. The car is driven by the
 * tyre's force (tyre_force), and the rotating parts turn with the wheel, not with the car: as a
 * rigid driveline (the model's m + dm) it is driven by Ft + dm a, which is Fd but for the slip's
 * share, dm a s, and for what the rotating parts give back or take while the slip changes. */
void est_slip_block(est_state_t *s, const obs_est_calib_t *c, est_blk_t *b)
{
    est_slip_t *t = &s->slip;
    int32_t aw = wheel_accel(t, c, b->dth);
    if ((t->ahead != 0u) && (s->brake.braking == 0u) && (b->brake == EST_BRAKE_RELEASED) &&
        (s->vx.tr_n >= (2u * EST_AW_WIN))) {
        /* A spin (the wheel turning apart from the car; the friction brakes known off, as
         * a brake would slow the wheel apart from the drive): the params' tyre curve need
         * not hold (leaving ice the force steps with the road's mu at the same slip, 1 to
         * 5.9 kN within a millisecond on make run-slip's drive), but the rotating parts'
         * balance does: the tyre takes what the drive does not put into the wheel's
         * acceleration, at most the curve's peak. */
        int32_t pk = est_mulk(t->fz, c->slip_pk);
        pk = (pk < 0) ? 0 : pk;
        t->ft = fx_clamp32(b->fd - fx_mul_asr_sat(c->dm, aw, EST_A_SH), -pk, pk);
        b->spun = 1u;
    }
    slip_speed(s, c, &b->vm, &b->dth);
    b->fm = t->ft + fx_mul_asr_sat(c->dm, t->a_car, EST_A_SH);
}

/* The launch's spin (t->spin) goes on while the wheel runs more than 1/16 ahead of the model
 * (innov against the predicted speed v_pred, V) or its tyre is beyond EST_SLIP_LEARN (on dry
 * road near the peak after the ice); the rotating parts' balance gives the tyre's force while
 * the wheel is ahead and for the 2 EST_AW_WIN blocks after (its acceleration's window catching
 * up), the curve (tyre_force) from there on. */
uint32_t est_spin_on(est_slip_t *t, int32_t innov, int32_t v_pred)
{
    uint32_t spin = 0u;
    if (innov > fx_asr32(v_pred, EST_SPIN_AHEAD_SH)) {
        t->ahead = 2u * EST_AW_WIN;
        spin = 1u;
    } else if (t->ahead > 0u) {
        t->ahead--;
    } else {
        /* the curve explains the wheel */
    }
    if (t->steep != 0u) {
        spin = 1u;
    }
    return spin;
}

/* Fx (F) with the tyre model: the tyre's force (tyre_force), driven by the model's acceleration
 * and the friction brake's (not ax: through the model error in the disturbance the slip would
 * feed back on itself, ax lower, Fx and the slip higher; at rest 0, as ax). The friction brakes
 * act on the car, not through the tyre, but the wheel slows with the car (without the brake's
 * share the tyre's braking slip read 0.15 points high on make run-slip's stop at 2 m/s^2, vx
 * 0.02 m/s high). */
int32_t est_slip_fx(est_state_t *s, const obs_est_calib_t *c, const est_blk_t *b)
{
    est_slip_t *t = &s->slip;
    int32_t a_t = (s->vx.v == 0) ? 0 : (b->amod - est_mulk(b->fb, s->mass.inv_mm));
    if (b->spun == 0u) {
        tyre_force(t, c, b->fd - fx_mul_asr_sat(c->dm, fx_mul_asr_sat(a_t, t->wheel, EST_Q30_SH),
                                                EST_A_SH), b->v);
    }
    t->a_car = a_t;
    return t->ft - b->fb;
}

/* The driven axle's load at the mass m (M) low-passed over EST_SLIP_MASS_SH blocks, for the
 * tyre force fx (F) and sin(grade) s_q30: the slip's share of the speed scales with 1 / Fz, and
 * a step of the mass would step the speed the RLS reads its next accelerations from (a mass 7 %
 * lighter, 0.03 m/s at 20 m/s and 2 % slip within a window: the RLS read the car ever lighter). */
void est_slip_load(est_slip_t *t, const obs_est_calib_t *c, int32_t m, int32_t fx, int32_t s_q30)
{
    int32_t mg_s;
    t->m_slip += fx_asr32(m - t->m_slip, EST_SLIP_MASS_SH);
    mg_s = est_static_load(c, t->m_slip, s_q30);
    t->fz = est_mulk(mg_s, c->fz_a2) - est_mulk(fx, c->fz_h);
    if (c->slip_rear != 0u) {
        t->fz = mg_s - t->fz;
    }
}
