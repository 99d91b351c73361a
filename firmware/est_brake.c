/* The friction brake (estimator.h est_brake_t, docs/estimator.md): its force from the vx
 * filter's disturbance, told by the brake switch, by the deceleration without one, and by the
 * regeneration's limits with series blending (est_regen_at_limit); the brakes' hold at rest; and
 * the grade carried on along its slope while the brake freezes the RLS (grade_carry). */
#include "est_internal.h"

#define CARRY_SH 16u   /* Q16: the distances (m) and a distance over X0 (grade_carry) */
#define TB_SH 24u      /* kv_tb is Tb 2^24 (calib.h) */

/* Series brake blending (brake_blending = 1): the friction brakes act only while the
 * regeneration brakes at a limit, the force m regen_decel (at the estimated mass) or the power
 * regen_power, each less the margin. fd is the block's drive force (F), v the fused speed (V);
 * the power compares as -fd v (F V = Q24 W), without a division. The limits are the torque
 * request's, which the inverter's controller turns into current with the params' motor: a hot
 * magnet or a saturated q axis reaches them with less regeneration than they say, by the
 * params' torque per the estimated one (to_cmd). */
uint32_t est_regen_at_limit(const est_state_t *s, const obs_est_calib_t *c, int32_t fd, int32_t v)
{
    int32_t f_lim = est_mulk(s->mass.m, c->regen_m);
    int32_t fb = q31_sat(fx_asr64(-(int64_t)fd * s->brake.to_cmd, 29u));
    uint32_t at = 0u;
    if ((f_lim > 0) && (fb >= f_lim)) {
        at = 1u;
    }
    if ((c->regen_w > 0) && (fx_asr64((int64_t)fb * v, EST_F_SH + EST_V_SH) >= c->regen_w)) {
        at = 1u;
    }
    return at;
}

/* The grade under the brake (the RLS is frozen there): carried on along its slope over
 * distance. x2_lp follows x2 over grade_carry_m of road (a first-order lag in distance: on a
 * ramp of slope k it lags by k X0), so at the brake x2 - x2_lp = k X0 is the slope per X0; the
 * brake carries x2 on with it for at most grade_carry_max_m. Distances in Q16 m, no division. */
static void grade_carry(est_state_t *s, const obs_est_calib_t *c, int32_t v, uint32_t was_braking)
{
    est_brake_t *bk = &s->brake;
    est_mass_t *ms = &s->mass;
    int32_t dx = fx_mul_asr_sat(v, c->kv_tb, TB_SH);   /* this block's distance */
    if ((bk->braking != 0u) && (was_braking == 0u)) {
        bk->x2_0 = ms->x2;
        bk->x2_k = ms->x2 - fx_hi32(bk->x2_lp);
        bk->bx = 0;
    }
    /* crawling or stopped (v <= v_move), the grade is not followed (the RLS is gated too) */
    if ((v > c->v_move) && (bk->braking != 0u)) {
        int32_t r;
        bk->bx = (bk->bx > (c->carry_max - dx)) ? c->carry_max : (bk->bx + dx);
        r = q31_sat(fx_asr64((int64_t)bk->bx * c->carry_inv, CARRY_SH));   /* distance / X0, Q16 */
        ms->x2 = fx_clamp32(q31_sat((int64_t)bk->x2_0 + fx_asr64((int64_t)bk->x2_k * r, CARRY_SH)),
                            -c->x2_max, c->x2_max);
        est_set_grade(ms, c);
    }
    if (v > c->v_move) {
        int32_t step = fx_clamp32(q31_sat(fx_asr64((int64_t)dx * c->carry_inv, CARRY_SH)), 0,
                                  EST_ONE_Q16);
        /* A times the Q16 step, times 2^16: Q56 */
        bk->x2_lp += (int64_t)(ms->x2 - fx_hi32(bk->x2_lp)) * step * EST_ONE_Q16;
    }
}

/* At rest the brakes hold the car against what the static rolling friction leaves of the drive
 * and grade forces (EQUATIONS.md "Standstill"), at the last moving mass and grade: backwards
 * always (the driver's or a hill-hold brake), forwards while the pedal is pressed (else the car
 * sets off). Only once the car has been at rest for rest_blocks: the crawl into a stop reads as
 * rest in the speed gate. The tyre force Fx stays the drive's there, as the closed forms'. */
static void brake_at_rest(const est_state_t *s, const obs_est_calib_t *c, est_blk_t *b)
{
    int32_t f_free = b->fd - fx_mul_asr_sat(s->mass.m, s->mass.gs, EST_A_SH);
    int32_t f_static = fx_mul_asr_sat(s->mass.m, c->gmu, EST_A_SH);
    b->fb_out = 0;
    if (s->vx.rest >= c->rest_blocks) {
        if (f_free < -f_static) {
            b->fb_out = -f_free - f_static;
        } else if ((b->brake == EST_BRAKE_PRESSED) && (f_free > f_static)) {
            b->fb_out = f_free - f_static;
        } else {
            /* static rolling friction holds it */
        }
    }
    b->fb = 0;
    b->st &= ~OBS_ST_BRAKING;
    if (b->fb_out > 0) {
        b->st |= OBS_ST_BRAKING;
    }
}

/* The friction brake: what the deceleration needs beyond the model, from the disturbance.
 * With the switch, the disturbance before the press is the model's own error, kept aside
 * and restored at the release. Without it, an unexplained deceleration beyond brake_det
 * reads as braking (less than that reads as grade). With series blending, below the
 * regeneration's limits the friction brakes are off whatever the switch says: the model is
 * then complete, and mass and grade go on updating through the regenerative braking. */
void est_brake_step(est_state_t *s, const obs_est_calib_t *c, est_blk_t *b)
{
    est_brake_t *bk = &s->brake;
    uint32_t sw = b->brake, was_braking = bk->braking;
    if ((c->blend != 0u) && (est_regen_at_limit(s, c, b->fd, b->v) == 0u)) {
        sw = EST_BRAKE_RELEASED;
    }
    if (sw != EST_BRAKE_UNKNOWN) {
        if ((sw == EST_BRAKE_PRESSED) && (bk->braking == 0u)) {
            bk->d_ref = b->d;
            bk->braking = 1u;
        } else if ((sw != EST_BRAKE_PRESSED) && (bk->braking != 0u)) {
            s->vx.d = (int64_t)bk->d_ref * EST_WIDE;
            bk->braking = 0u;
            b->ax = b->amod + bk->d_ref;
        } else {
            /* unchanged */
        }
    } else {
        int32_t dn = fx_hi32(s->vx.d);
        bk->d_ref = 0;
        if ((bk->braking == 0u) && (dn < -c->brake_det)) {
            bk->braking = 1u;
        } else if ((bk->braking != 0u) && (dn > -(c->brake_det / 2))) {
            bk->braking = 0u;
        } else {
            /* unchanged */
        }
    }
    if (bk->braking != 0u) {
        b->fb = -fx_mul_asr_sat(s->mass.mm, fx_hi32(s->vx.d) - bk->d_ref, EST_A_SH);
        b->fb = (b->fb < 0) ? 0 : b->fb;
        bk->hold = c->hold_blocks;
        b->st |= OBS_ST_BRAKING;
    }
    b->fb_out = b->fb;
    if (s->vx.v == 0) {
        brake_at_rest(s, c, b);
    }
    grade_carry(s, c, b->v, was_braking);
}
