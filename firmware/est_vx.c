/* The vx filter (estimator.h est_vx_t, docs/estimator.md): a steady-state Kalman filter on
 * [vx, disturbance] driven by the model's acceleration and updated from the car's mean speed
 * over the last EST_VX_MEAN blocks (the rotor's travel), coasting on the model while the wheel
 * is not the car's speed (spin or lock), from its snapshot of two sub-periods before. */
#include "est_internal.h"

typedef char vx_mean_half_is_its_half[((2u * (uint32_t)EST_VX_MEAN_HALF) == EST_VX_MEAN) ? 1 : -1];

/* While braking the disturbance is the brake force, which rises and falls within a second:
 * the filter's loop runs twice as fast there (K1 x 2, K2 x 4: natural frequency x 2, the same
 * damping), so that the brake force lags less. Measured with make score: the brake force's
 * RMS 0.3-2.3 points of its peak lower on every cycle, ax RMS +0.002-0.005 m/s^2. */
#define EST_BRAKE_K1_GAIN 2
#define EST_BRAKE_K2_GAIN 4

/* The rotor's travel since the last block: the angle's difference modulo one turn, around
 * the travel the rotor speed predicts (beyond 3 140 rad/s, half a turn per 1 ms block, the
 * difference alone would alias; the prediction is within a few counts of the travel). */
int64_t est_travel(est_vx_t *x, const obs_est_calib_t *c, int32_t wm, uint32_t theta_cnt)
{
    uint32_t th = theta_cnt * c->th_k;
    int64_t dth = 0;
    if (x->th_seen != 0u) {
        int64_t pred = fx_asr64((int64_t)wm * c->th_wm.k, c->th_wm.sh);
        dth = pred + fx_wrap_diff(th, x->th_prev + (uint32_t)(uint64_t)pred);
        if (x->tr_n < (2u * EST_AW_WIN)) {
            x->tr_n++;   /* after a reset the windows fill before they are read */
        }
    }
    x->th_prev = th;
    x->th_seen = 1u;
    return dth;
}

/* The car's travel dth (turn32) of this block into the last EST_VX_MEAN blocks' sum (as
 * est_slip.c's wheel_accel). */
void est_vx_travel(est_vx_t *x, int64_t dth)
{
    x->vx_sum += dth - x->vx_ring[x->vx_at];
    x->vx_ring[x->vx_at] = dth;
    x->vx_at = (x->vx_at + 1u) & (EST_VX_MEAN - 1u);
}

/* The filter's snapshots (est_vx_t snap_*): this block's model acceleration into both sums,
 * and at a sub-period's end (not while slipping) a new snapshot. */
static void snap_block(est_vx_t *x, const obs_est_calib_t *c, uint32_t blk, int32_t amod)
{
    uint32_t i;
    for (i = 0u; i < 2u; i++) {
        x->snap_a[i] = q31_sat((int64_t)x->snap_a[i] + amod);
        x->snap_n[i]++;
    }
    if (((blk + 1u) >= c->rls_decim) && (x->slip == 0u)) {
        x->snap_v[1] = x->snap_v[0];
        x->snap_d[1] = x->snap_d[0];
        x->snap_a[1] = x->snap_a[0];
        x->snap_n[1] = x->snap_n[0];
        x->snap_v[0] = x->v;
        x->snap_d[0] = fx_hi32(x->d);
        x->snap_a[0] = 0;
        x->snap_n[0] = 0u;
    }
}

/* Moving: the filter's prediction vp from the model and its update from the car's speed, or
 * the coast while the wheel is not the car's speed. */
static void vx_update(est_state_t *s, const obs_est_calib_t *c, est_blk_t *b)
{
    est_vx_t *x = &s->vx;
    int64_t vp = x->v + (((int64_t)b->amod + b->d) * c->kv_tb);
    int32_t innov = b->vm - fx_hi32(vp);
    uint32_t spin = 0u;
    if (s->slip.spin != 0u) {
        spin = est_spin_on(&s->slip, innov, fx_hi32(vp));
    }
    if ((q31_abs_sat(innov) > c->v_gate) || (spin != 0u)) {
        /* The wheel is not the car's speed (spin or lock): coast on the model, and give
         * up after coast_max blocks (the model has lost it: restart at the wheel). The
         * wheel has misled the filter for some blocks already: at the first such block,
         * go back to the filter of two sub-periods ago and coast from there. */
        if (x->slip == 0u) {
            x->d = (int64_t)x->snap_d[1] * EST_WIDE;
            vp = x->snap_v[1] + ((int64_t)x->snap_a[1] * c->kv_tb) +
                 ((int64_t)x->snap_d[1] * (int32_t)x->snap_n[1] * c->kv_tb);
        }
        x->slip = 1u;
        x->coast++;
        if ((x->coast > c->coast_max) && (spin == 0u)) {
            vp = (int64_t)b->vm * EST_WIDE;
            x->coast = 0u;
        }
    } else {
        x->slip = 0u;
        s->slip.spin = 0u;
        s->slip.ahead = 0u;
        x->coast = 0u;
        int64_t k1 = c->k1_q32, k2 = c->k2_q24;
        if (s->brake.braking != 0u) {
            k1 *= EST_BRAKE_K1_GAIN;
            k2 *= EST_BRAKE_K2_GAIN;
        }
        /* The update from the car's mean speed over the last EST_VX_MEAN blocks, the
         * rotor's travel, against the filter's speed at their middle: the PLL's speed
         * (which the gate above judges by) errs by 0.3 rad/s correlated over tens of ms,
         * which passed into the disturbance, ax and the brake force; the travel's error is
         * one count (75 um) over any span (make score, the built-in profile: ax RMS 0.017
         * -> 0.009 m/s^2 with one block's travel, 0.007 with 4 blocks', 0.006 with 8 or
         * 16; brake 6.3 -> 4.9, 4.1, 3.9, 3.9 % of its peak). */
        if (x->tr_n >= EST_VX_MEAN) {
            innov = fx_asr32(est_mulk64(x->vx_sum * (int64_t)c->rls_decim, c->v_th),
                             EST_VX_MEAN_SH) -
                    fx_hi32(vp - ((((int64_t)b->amod + b->d) * c->kv_tb) * EST_VX_MEAN_HALF));
        }
        vp += (int64_t)innov * k1;
        /* V times K2 (Q24 of 1/s) is Q40 of m/s^2: the disturbance is Q56 */
        x->d += (int64_t)innov * k2 * EST_ONE_Q16;
    }
    x->v = (vp < 0) ? 0 : vp;
    b->ax = b->amod + fx_hi32(x->d);
}

/* The filter's step: at rest, setting off, or moving (vx_update); then its snapshots. */
void est_vx_step(est_state_t *s, const obs_est_calib_t *c, est_blk_t *b)
{
    est_vx_t *x = &s->vx;
    if ((b->wm == 0) && (b->v <= c->v_stop)) {
        /* At rest: the car is held (static friction, brake); nothing to fuse or integrate. */
        x->v = 0;
        x->slip = 0u;
        s->slip.spin = 0u;
        s->slip.ahead = 0u;
        x->coast = 0u;
        if (x->rest < c->rest_blocks) {
            x->rest++;
        }
        b->ax = 0;
    } else if (x->v == 0) {
        x->rest = 0u;
        /* Setting off (the rotor speed has left the PLL's standstill gate): start at the wheel
         * speed. No update of d: around the gate the speed flickers between 0 and the gate's
         * value, and each innovation would wind d up while vx is reset at rest. */
        x->v = (int64_t)b->vm * EST_WIDE;
        b->ax = b->amod + b->d;
    } else {
        vx_update(s, c, b);
    }
    snap_block(x, c, s->mass.blk, b->amod);
}
