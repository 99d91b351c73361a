/* The brake-light switch's plausibility (estimator.h est_switch_t, docs/estimator.md "The brake
 * switch's faults"): stuck pressed, stuck released and chatter, each told by what the vehicle
 * does against what the switch says. A fault is latched until the estimator's reset; while it
 * stands the estimators take the switch as unknown (the fallback without a switch) and the
 * status says OBS_ST_FAULT_BRAKE_SWITCH. */
#include "est_internal.h"

/* Stuck pressed: pressed while the car accelerates (the last block's acceleration out beyond
 * half of brake_det) on a positive drive force, moving, with no brake force seen (the
 * disturbance since the press within half of brake_det): counted over the time pressed, the
 * count restarting at every release. */
static uint32_t stuck_pressed(est_switch_t *w, const est_state_t *s, const obs_est_calib_t *c,
                              const est_blk_t *b)
{
    const int32_t half = c->brake_det / 2;
    if ((b->v > c->v_move) && (b->fd > 0) && (s->vx.a_last > half) &&
        ((b->d - s->brake.d_ref) > -half)) {
        w->pressed_n++;
    }
    return (w->pressed_n >= c->sw_pressed_blocks) ? 1u : 0u;
}

/* Stuck released (blending known only): the friction signature of a stop, the regeneration at
 * its limit and the car decelerating beyond the model as it was when the limit was reached
 * (the disturbance's fall less the grade's rise since: the RLS updates through a released
 * switch and takes the friction for grade) by half of brake_det, while the switch says
 * released; a stop counts once that has stood sw_sig_blocks, and ends with the drive force or
 * at rest. */
static uint32_t stuck_released(est_switch_t *w, const est_state_t *s, const obs_est_calib_t *c,
                               const est_blk_t *b)
{
    if ((c->blend != 0u) && (b->v > c->v_move) &&
        (est_regen_at_limit(s, c, b->fd, b->v) != 0u)) {
        const int32_t u = b->d - s->mass.x2;
        if (w->in_stop == 0u) {
            w->in_stop = 1u;
            w->u0 = u;
        }
        if ((u - w->u0) < -(c->brake_det / 2)) {
            w->sig_n++;
            if (w->sig_n == c->sw_sig_blocks) {
                w->stops++;
            }
        }
    } else if ((b->fd >= 0) || (s->vx.v == 0)) {
        w->in_stop = 0u;
        w->sig_n = 0u;
    } else {
        /* the stop goes on */
    }
    return (w->stops >= c->sw_stops) ? 1u : 0u;
}

/* Chatter: each edge of the switch adds sw_edge_w blocks to a bucket that leaks one a block;
 * beyond a second's blocks it changes more often than switch_chatter_hz. */
static uint32_t chatter(est_switch_t *w, const obs_est_calib_t *c, uint32_t sw)
{
    if ((w->seen != 0u) && (sw != w->last)) {
        w->chatter = (w->chatter > (UINT32_MAX - c->sw_edge_w)) ? UINT32_MAX
                                                                 : (w->chatter + c->sw_edge_w);
    }
    if (w->chatter > 0u) {
        w->chatter--;
    }
    w->last = sw;
    w->seen = 1u;
    return (w->chatter > c->sw_edge_max) ? 1u : 0u;
}

void est_switch_step(est_state_t *s, const obs_est_calib_t *c, est_blk_t *b)
{
    est_switch_t *w = &s->sw;
    const uint32_t sw = b->brake;
    if ((w->fault == 0u) && (sw != EST_BRAKE_UNKNOWN)) {
        uint32_t bad = chatter(w, c, sw);
        if (sw == EST_BRAKE_PRESSED) {
            bad |= stuck_pressed(w, s, c, b);
            w->in_stop = 0u;
            w->sig_n = 0u;
            w->stops = 0u;   /* it presses: it is not stuck released */
        } else {
            w->pressed_n = 0u;
            bad |= stuck_released(w, s, c, b);
        }
        if (bad != 0u) {
            w->fault = OBS_ST_FAULT_BRAKE_SWITCH;
            if (s->brake.braking != 0u) {
                /* as a release: the disturbance before the press back, the brake gone (the
                 * switch-unknown rule decides from here) */
                s->vx.d = (int64_t)s->brake.d_ref * EST_WIDE;
                s->brake.braking = 0u;
                b->d = s->brake.d_ref;
            }
        }
    }
    if (w->fault != 0u) {
        b->brake = EST_BRAKE_UNKNOWN;
        b->st |= OBS_ST_FAULT_BRAKE_SWITCH;
    }
}
