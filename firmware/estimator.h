/* The estimators beyond the paper (docs/estimator.md): vehicle speed and acceleration fused with
 * the measured wheel speed (a steady-state Kalman filter on [vx, disturbance]), mass and road
 * grade online (recursive least squares with separate forgetting, Vahidi et al. 2005), and the
 * friction-brake force, with the outputs Fx, Fzf, Fzr, ax, vx re-based on them.
 *
 * Two rates (the background task's block convention, bg_task.h): the PWM task adds each sample
 * into the block's accumulator (est_accumulate, a few instructions), the background task runs
 * estimator_block() once per closed block of `decim` samples with that accumulator, and writes a
 * result that the PWM task copies into every output two blocks later (est_publish). The state is
 * the caller's, the calibration const (obs_calib_t.est). No HAL, no heap, no floating point.
 *
 * The code, one file per seam (est_internal.h between them): estimator.c the block's order,
 * est_vx.c the vx filter, est_mass.c mass and grade (RLS), est_batch.c the first launch's batch
 * start, est_brake.c the friction brake, est_slip.c the tyre's slip and a launch's spin,
 * est_out.c the outputs.
 *
 * Fixed-point formats of the background (all int32 unless said):
 *   V  Q16 m/s        (LSB 1.5e-5 m/s);  the fused speed is Q48 in 64 bits
 *   A  Q24 m/s^2      (LSB 6.0e-8 m/s^2); the disturbance is Q56 in 64 bits
 *   F  Q8 N           (LSB 3.9e-3 N, range +-8.4 MN)
 *   M  Q8 kg          (LSB 3.9e-3 kg)
 *   P  Q30            (the RLS covariances and forgetting factors)
 *   the RLS unknowns x1 = m0 / (m + dm), Q28; x2 = (m / (m + dm)) g (mu + sin(grade)), A. */
#ifndef ESTIMATOR_H
#define ESTIMATOR_H

#include <stdint.h>
#include "fixed.h"
#include "calib.h"
#include "observer.h"

#define EST_TM_SHIFT 5u      /* each sample adds tm_q31 / 2^5: a block of up to 32 fits int32 */
#define EST_WINDOW_MAX 16u   /* largest rls_window */
#define EST_BATCH_REF 4u     /* sub-periods of the batch start's reference (est_batch.c) */
#define EST_BATCH_REF_SH 2u  /* EST_BATCH_REF = 2^EST_BATCH_REF_SH: its means are shifts */
#define EST_AW_WIN 16u       /* blocks of each of the wheel acceleration's two travel windows */
#define EST_VX_MEAN_SH 3u    /* the vx filter's measurement: the mean speed of 2^this blocks */
#define EST_VX_MEAN (1u << EST_VX_MEAN_SH)
#define EST_VX_MEAN_HALF 4   /* EST_VX_MEAN / 2, signed: the blocks back to the mean's middle */

/* The brake switch as the HAL gives it (hal.h HAL_BRAKE_*; the estimators include no HAL:
 * firmware/task/pwm_task.c checks that the values agree). */
#define EST_BRAKE_RELEASED 0u
#define EST_BRAKE_PRESSED 1u
#define EST_BRAKE_UNKNOWN 2u

/* The ISR's hand-off for one block: written by the PWM task during the block, read and cleared
 * by the background task after it (one per block parity: the background task's block convention,
 * bg_task.h). */
typedef struct {
    int32_t tm;       /* sum of tm_q31 / 2^5 over the block's samples */
    int32_t wm;       /* wm_q31 of the block's last sample (the PLL has smoothed it already) */
    uint32_t brake;   /* EST_BRAKE_* of the block's last sample (est_close) */
    uint32_t theta;   /* theta_cnt of the block's last sample: the wheel's travel (est_close) */
    /* The flux estimator's sample of the block (est_volt): hal_voltages_read's fields and the
     * angle of vs, the speed and the currents */
    obs_sample_t vs;
    q15_t v_id, v_iq;
    int32_t v_wm;
    /* Tm's factor of iq in this slot's block (observer tm_k[0], set at the block's start): the
     * background, done with block k, leaves block k + 2's there (bg_task.c: the flux estimate's
     * and the flux map's at block k's last current); 0: none (the params') */
    q31_t tm_k;
} est_acc_t;

/* One block's results, in the output formats (Q31 of the full scales, calib --signals): the
 * PWM task copies them into obs_output_t (est_publish). */
typedef struct {
    q31_t fx_q31, fzf_q31, fzr_q31, ax_q31, vx_q31;
    uint32_t status;   /* OBS_ST_STANDSTILL and the estimator bits (OBS_ST_EST_*) */
    q31_t mass_q31, grade_q31, fbrake_q31;
    q31_t flux_q31, magnet_q31;   /* the flux estimator's (est_flux.c) */
} est_result_t;

/* The status bits the estimator owns in an output when it is enabled. */
#define EST_ST_MASK (OBS_ST_STANDSTILL | OBS_ST_VX_LIMIT | OBS_ST_EST_CONVERGED | \
                     OBS_ST_BRAKING | OBS_ST_WHEEL_SLIP | OBS_ST_EST_RESET | \
                     OBS_ST_FAULT_BRAKE_SWITCH | OBS_ST_FLUX_EST)

/* The caller-owned state, one part per seam of the estimator (fields private to firmware/est*.c;
 * est_internal.h). */

/* The vx filter (est_vx.c): the steady-state Kalman filter on [vx, disturbance], its snapshots,
 * and the rotor's and the car's travel. */
typedef struct {
    int64_t v;                   /* fused speed, Q48 m/s */
    int64_t d;                   /* disturbance acceleration, Q56 m/s^2 */
    int32_t a_last;              /* A: the last block's acceleration out (the drive force's
                                    share of the rotating parts, estimator.c drive_force) */
    /* the filter as it was one and two sub-periods ago, and the model's acceleration since
     * (A sums): a spin or lock is seen some blocks late, and the filter goes back to before */
    int64_t snap_v[2];
    int32_t snap_d[2], snap_a[2];
    uint32_t snap_n[2];
    uint32_t slip;               /* the wheel is not the car's speed: the filter coasts */
    uint32_t coast, rest;        /* blocks coasting; blocks at rest (up to rest_blocks) */
    uint32_t th_prev, th_seen;   /* turn32: the last block's rotor angle; whether there is one */
    /* blocks with a travel since the reset (at most 2 EST_AW_WIN): the windows are full */
    uint32_t tr_n;
    /* turn32: the car's travel in each of the last EST_VX_MEAN blocks and its sum */
    int64_t vx_ring[EST_VX_MEAN];
    int64_t vx_sum;
    uint32_t vx_at;
} est_vx_t;

/* Mass and grade (est_mass.c): the RLS unknowns, covariances and what follows from them, and the
 * sub-periods' sums and rings. */
typedef struct {
    int32_t x1, x2;              /* m0 / (m + dm) (Q28), (m / (m + dm)) g (mu + sin(grade)) (A) */
    int32_t ratio;               /* (m + dm) / m, Q28 */
    int32_t gs;                  /* g sin(grade), A */
    int32_t p1, p2;              /* RLS covariances, P */
    int32_t m, mm;               /* mass, mass + delta-m (M) */
    est_k_t inv_mm;              /* 1 / (m + dm): F -> A */
    int32_t phi_lp, z_lp;        /* A: recent means of the regressor and the output */
    uint32_t fresh, updates;     /* the means are of another stretch; mass updates (to conv) */
    int64_t u_sub;               /* F: sum of the drive force less drag over this sub-period
                                    (1000 blocks beyond 8.4 kN: beyond 32 bits) */
    int64_t u_mom;               /* F: its first moment, the sum of r u_r (r the block's place) */
    int64_t x_sub;               /* turn32: the rotor's travel over this sub-period */
    int32_t u_ring[EST_WINDOW_MAX + 1u];  /* F: sub-period means of the drive force less drag */
    int32_t v_ring[EST_WINDOW_MAX + 1u];  /* V: sub-period means of the wheel speed */
    uint32_t ring_at, run, sub_ok, blk;
} est_mass_t;

/* The first launch's batch least squares (est_batch.c): its phase (0 waiting, 1 running, 2
 * done), its sub-periods since the start, whether this sub-period was free of slip and brake;
 * the regressor's integral and the reference's sums of it and of the speed (F sub-periods, V),
 * the last sub-period's first moment of the force (F), the prior (Q28), and its sums of Psi^2,
 * Psi w, Psi t, t w, t^2 (Psi, w in Q10 m/s, t half sub-periods). */
typedef struct {
    uint32_t phase, bj, sub_free;
    int64_t psi, vr, pr;
    int32_t phi, x1, v0, x2;     /* ..., the start's mean speed (V) and x2 (A) */
    int64_t pp, pw, pt, tw, tt;
} est_batch_t;

/* The friction brake (est_brake.c) and the grade carried on under it. */
typedef struct {
    int32_t d_ref;               /* A: the disturbance before the brake was pressed */
    uint32_t braking, hold;      /* braking; blocks mass and grade still wait after it */
    int64_t x2_lp;               /* x2 low-passed over distance, Q56 */
    int32_t x2_0, x2_k, bx;      /* A: x2 and its slope per X0 at the brake; Q16 m since */
    int32_t to_cmd;              /* Q29: the params' torque per the block's, tm_k_iq / acc tm_k
                                    (est_regen_at_limit) */
} est_brake_t;

/* The tyre's slip (est_slip.c) and a launch's spin. */
typedef struct {
    int32_t ft, fz;              /* F: the last block's driven tyre force and its axle's load */
    int32_t a_car;               /* A: the last block's model acceleration (tyre_force's) */
    uint32_t tyre_hold;          /* blocks mass and grade still wait after a slip near the peak */
    int32_t m_slip;              /* M: the mass the slip's axle load is taken at (low-passed) */
    int32_t wheel;               /* Q30: the wheel's speed over the car's, this block's slip */
    uint32_t r_slip;             /* Q15: Ft / (peak Fz) of this block's slip */
    uint32_t steep;              /* this block's slip beyond EST_SLIP_LEARN (a spin goes on) */
    uint32_t spin;               /* the launch's wheel beyond its tyre's curve (batch_solve) */
    uint32_t ahead;              /* blocks the spin's balance still holds: 2 EST_AW_WIN while
                                    the wheel runs ahead of the model, counting down after */
    /* turn32: the rotor's travel in each of the last 2 EST_AW_WIN blocks (aw_ring[aw_at] the
     * oldest), and its sums over the last EST_AW_WIN (aw_s1) and the EST_AW_WIN before (aw_s0) */
    int64_t aw_ring[2u * EST_AW_WIN];
    int64_t aw_s1, aw_s0;
    uint32_t aw_at;
} est_slip_t;

/* The brake-light switch's plausibility (est_switch.c): its faults, latched until a reset. */
typedef struct {
    uint32_t fault;              /* OBS_ST_FAULT_BRAKE_SWITCH: the estimators take it as unknown */
    uint32_t last, seen;         /* the last block's switch; whether there is one */
    uint32_t pressed_n;          /* blocks pressed while accelerating on the drive, no brake seen */
    uint32_t in_stop;            /* the regeneration at its limit since u0, released */
    int32_t u0;                  /* A: the disturbance less x2 when it reached the limit */
    uint32_t sig_n, stops;       /* blocks of this stop's friction signature released; stops so */
    uint32_t chatter;            /* blocks: the edges' leaky bucket */
} est_switch_t;

/* The RLS watching itself (est_watch.c): updates in a row each condition has stood, the
 * residual's mean, and the grade updates until a reset grade is valid again. */
typedef struct {
    uint32_t e_n, m_n, g_n, p1_n, p2_n;   /* error implausible, x1 or x2 at a bound, p1 or p2
                                             at its floor with the residual high */
    int32_t r, r1;               /* A: |e| low-passed over watch_n updates; the mass's |e1| over
                                    watch_n mass updates */
    uint32_t grade_wait;         /* OBS_ST_EST_RESET stands while > 0 */
    uint32_t resets;             /* resets since init (for a master to read) */
} est_watch_t;

/* The flux estimator (est_flux.c): the filtered flux, its updates, the delivery's factor. */
typedef struct {
    int64_t x;                   /* L 2^32: the filtered flux */
    uint32_t n;                  /* updates so far (up to n_est: then estimated) */
    int32_t inv_del;             /* Q30: 1 / (the delivery's factor), learned or 1 */
    int32_t last;                /* L: the last update's flux of one sample */
    /* the torque's factor (calib.h tm_k_iq) from it, 0: the params'; k is the previous block's
     * k_next, so that the interrupt takes it with the block whose results publish its flux */
    int32_t k, k_next;
} est_flux_t;

typedef struct {
    est_vx_t vx;
    est_mass_t mass;
    est_batch_t batch;
    est_brake_t brake;
    est_slip_t slip;
    est_switch_t sw;
    est_watch_t watch;
    est_flux_t flux;
    uint32_t ok;                 /* an accepted and enabled calibration (estimator_init) */
} est_state_t;

/* init and result_reset take the accepted calibration (calib.h calib_accept) or NULL, and check
 * nothing themselves. init: NULL, or enable = 0, makes every block keep the reset results; then
 * reset. reset: mass and grade back to the params', vx 0.
 * result_reset: the results before any block completed (mass m0, grade phi, no brake, vx 0). */
void estimator_init(est_state_t *s, const obs_calib_t *c);
void estimator_reset(est_state_t *s, const obs_calib_t *c);
void estimator_result_reset(const obs_calib_t *c, est_result_t *r);

/* The background's work for one closed block: reads *acc and clears it, writes *r. */
void estimator_block(est_state_t *s, const obs_calib_t *c, est_acc_t *acc, est_result_t *r);

/* PWM task, every sample, after observer_step: this sample's torque into the block's sum. */
static inline void est_accumulate(est_acc_t *a, const obs_output_t *o)
{
    /* modulo 2^32 (fx_wrap_diff): a block's sum fits, and an accumulator nobody clears (no
     * background running) must wrap rather than overflow */
    a->tm = fx_wrap_diff((uint32_t)a->tm + (uint32_t)fx_asr32(o->tm_q31, EST_TM_SHIFT), 0u);
}

/* PWM task, at the block's last sample (after est_accumulate): its rotor speed, switch and
 * rotor angle (counts). */
static inline void est_close(est_acc_t *a, const obs_output_t *o, uint32_t brake,
                             uint32_t theta_cnt)
{
    a->wm = o->wm_q31;
    a->brake = brake;
    a->theta = theta_cnt;
}

/* PWM task, at the flux estimator's sample of the block, whose voltages hal_voltages_read has
 * written into a->vs: its angle (counts), speed and currents beside them. */
static inline void est_volt(est_acc_t *a, const obs_output_t *o, uint32_t theta_cnt)
{
    a->vs.theta_cnt = (uint16_t)theta_cnt;
    a->v_wm = o->wm_q31;
    a->v_id = o->id_q15;
    a->v_iq = o->iq_q15;
}

/* PWM task, every sample: the published results into the output. Enabled, they replace Fx,
 * Fzf, Fzr, ax, vx and the estimator's status bits; either way they give mass, grade, brake. */
static inline void est_publish(const est_result_t *r, uint32_t enable, obs_output_t *o)
{
    if (enable != 0u) {
        o->fx_q31 = r->fx_q31;
        o->fzf_q31 = r->fzf_q31;
        o->fzr_q31 = r->fzr_q31;
        o->ax_q31 = r->ax_q31;
        o->vx_q31 = r->vx_q31;
        o->status = (o->status & ~EST_ST_MASK) | r->status;
    }
    o->mass_q31 = r->mass_q31;
    o->grade_q31 = r->grade_q31;
    o->fbrake_q31 = r->fbrake_q31;
    o->flux_q31 = r->flux_q31;
    o->magnet_q31 = r->magnet_q31;
}

#endif
