/* Mass and grade (estimator.h est_mass_t, docs/estimator.md): recursive least squares on
 * Vahidi's model integrated over a window of sub-periods, with separate forgetting for the two
 * unknowns (rls_update), on the sub-periods' sums of the drive force and the wheel's travel
 * (rls_block, which also hands each sub-period to the first launch's batch start, est_batch.c),
 * and the mass, its inverse and the grade from the unknowns (est_set_mass, est_set_grade). */
#include <stddef.h>
#include "est_internal.h"

/* From the RLS unknowns x1 = m0 / M (M = m + dm) and x2 = (m / M) g (mu + sin(grade)): M and
 * its inverse (a factor from F to A, k = 2^(24 + sh) / M, sh from the calibration so that k <
 * 2^31 down to the lightest mass the bounds allow), m, and g sin(grade) = x2 M / m - g mu. The
 * mass ratio M / m is Q28 (three divisions; only when x1 moved). */
void est_set_mass(est_mass_t *x, const obs_est_calib_t *c)
{
    x->mm = q31_sat(((int64_t)c->m0 * EST_ONE_Q28) / x->x1);
    x->m = x->mm - c->dm;
    x->inv_mm.sh = c->inv_m_sh;
    x->inv_mm.k = q31_sat(fx_pow2(EST_A_SH + c->inv_m_sh) / x->mm);
    x->ratio = q31_sat(((int64_t)x->mm * EST_ONE_Q28) / x->m);
}

/* A change of the torque's scale by this share of itself or more (1 / EST_RESCALE_FULL, 5 %)
 * reopens the mass covariance to its start; a smaller one in proportion to its square. */
#define EST_RESCALE_FULL 20

/* The torque's scale goes from k_was to k_now (the flux estimate's first value): the mass so far
 * was read at the old scale, which goes 1:1 into it, so x1 = m0 / (m + dm) follows as k_was /
 * k_now; the recent means restart and the updates wait as after a brake, while the window
 * still holds forces of the old scale. What the division does not carry (the grade learned at
 * the old scale, the reluctance torque that the flux does not scale) is a share of the change:
 * the covariance reopens by the change's square (a hot magnet's 10 % fully, a nominal one's
 * 0.4 % by 0.6 % of its start, which kept the mass learned at the launch). */
void est_mass_rescale(est_state_t *s, const obs_est_calib_t *c, int32_t k_was, int32_t k_now)
{
    est_mass_t *x = &s->mass;
    int64_t d = (int64_t)k_now - k_was;
    int32_t share = EST_ONE_Q30, p;
    d = (d < 0) ? -d : d;
    if ((d * EST_RESCALE_FULL) < k_was) {   /* below k_was < 2^31: the quotient is Q30 */
        share = (int32_t)(((d * EST_RESCALE_FULL) * EST_ONE_Q30) / k_was);
    }
    p = fx_mul_asr_sat(c->p1_init, fx_mul_asr_sat(share, share, EST_Q30_SH), EST_Q30_SH);
    x->x1 = fx_clamp32(q31_sat(((int64_t)x->x1 * k_was) / k_now), c->x1_min, c->x1_max);
    est_set_mass(x, c);
    est_set_grade(x, c);
    x->fresh = 1u;
    if (p > x->p1) {
        x->p1 = p;
    }
    s->brake.hold = c->hold_blocks;
}

void est_set_grade(est_mass_t *x, const obs_est_calib_t *c)
{
    x->gs = fx_clamp32(fx_mul_asr_sat(x->x2, x->ratio, EST_Q28_SH) - c->gmu, -c->gs_max, c->gs_max);
}

/* One scalar RLS step with forgetting lam: the gain's q = p / (lam + phi^2 p) is also the new
 * covariance, bounded to [p_min, p_max]. phi2_p = phi^2 p (P). Returns q (P). */
static int32_t rls_q(int32_t *p, int64_t phi2_p, int32_t lam, int32_t p_min, int32_t p_max)
{
    int64_t den = (int64_t)lam + phi2_p;
    int32_t q = q31_sat(((int64_t)*p * EST_ONE_Q30) / den);
    *p = fx_clamp32(q, p_min, p_max);
    return q;
}

/* The mass and grade update at the end of a window of rls_window sub-periods, all informative:
 * Vahidi's model integrated over the window Tw, z = x1 phi - x2 with
 *   z   = dv / Tw                  (A, measured: the wheel speed's change)
 *   phi = mean(Fd - Fair) / m0     (A, the regressor: from the torque alone, so noise-free:
 *                                   no errors in the variables)
 * and x1 = m0 / (m + dm), x2 = (m / (m + dm)) g (mu + sin(grade)). The grade updates every
 * time; the mass only when the regressor differs from its recent mean (torque changing). */
static void rls_update(est_state_t *s, const obs_est_calib_t *c, int32_t dv, int32_t u_sum,
                       int32_t v)
{
    est_mass_t *x = &s->mass;
    const int32_t a_lim = 0x0B000000;   /* |phi|, |z|, |e| <= 11 m/s^2 keep products in range */
    int32_t z = fx_clamp32(est_mulk(dv, c->z_dv), -a_lim, a_lim);
    int32_t phi = fx_clamp32(est_mulk(est_mulk(u_sum, c->u_win), c->phi_u), -a_lim, a_lim);
    int32_t e, q, dphi, dz, e1;
    const int32_t *e1_p = NULL;

    /* One error for both unknowns, before either moves (Vahidi's multiple forgetting). */
    e = fx_clamp32(z - fx_mul_asr_sat(x->x1, phi, EST_Q28_SH) + x->x2, -a_lim, a_lim);

    /* Mass: on the deviations from the recent means, z - z_lp = x1 (phi - phi_lp) plus the
     * grade's change over the means' span (small): the grade drops out, and the update needs
     * the regressor to deviate (the torque changing: excitation). */
    if (x->fresh != 0u) {
        /* the first update after a gap: the means are of another stretch of road */
        x->phi_lp = phi;
        x->z_lp = z;
        x->fresh = 0u;
    }
    dphi = phi - x->phi_lp;
    dz = z - x->z_lp;
    x->phi_lp += fx_mul_asr_sat(dphi, c->exc_lp, EST_Q30_SH);
    x->z_lp += fx_mul_asr_sat(dz, c->exc_lp, EST_Q30_SH);
    /* the batch start owns x1 meanwhile */
    if ((q31_abs_sat(dphi) > c->exc_min) && (s->batch.phase != 1u)) {
        int64_t phisq = ((int64_t)dphi * dphi) / EST_ONE_Q24;   /* A (Q24 of (m/s^2)^2), < 2^31 */
        int64_t phi2_p = fx_asr64(phisq * x->p1, EST_A_SH);     /* P */
        /* the grade's change over the means' lag: its slope over distance (x2 - x2_lp, per
         * grade_carry_m of road, est_brake.c) at this speed, times the lag rls_mean_s */
        int32_t trend = est_mulk(fx_mul_asr_sat(x->x2 - fx_hi32(s->brake.x2_lp), v, EST_V_SH),
                                 c->trend_k);
        e1 = fx_clamp32(dz + trend - fx_mul_asr_sat(x->x1, dphi, EST_Q28_SH), -a_lim, a_lim);
        e1_p = &e1;
        q = rls_q(&x->p1, phi2_p, c->lam1, c->p1_min, c->p1_max);
        /* dx1 (Q28) = q (P) dphi e1 (A * A / 2^24 = A) / 2^26 */
        x->x1 = fx_clamp32(x->x1 + fx_mul_asr_sat(q, fx_mul_asr_sat(dphi, e1, EST_A_SH),
                                                  EST_Q30_SH + EST_A_SH - EST_Q28_SH),
                           c->x1_min, c->x1_max);
        est_set_mass(x, c);
        if (x->updates < c->conv_updates) {
            x->updates++;
        }
    }

    /* Grade: regressor -1, every informative update. */
    q = rls_q(&x->p2, (int64_t)x->p2, c->lam2, c->p2_min, c->p2_max);
    x->x2 = fx_clamp32(x->x2 - fx_mul_asr_sat(q, e, EST_Q30_SH), -c->x2_max, c->x2_max);
    est_set_grade(x, c);
    est_watch_rls(s, c, e, e1_p);
}

/* A sub-period's end: its means into the rings, the batch start's step, and the update when the
 * last rls_window + 1 sub-periods were all informative. */
static void sub_end(est_state_t *s, const obs_est_calib_t *c)
{
    est_mass_t *x = &s->mass;
    uint32_t n = c->rls_window, at = x->ring_at, oldest;
    int32_t v_mean = est_mulk64(x->x_sub, c->v_th);
    x->u_ring[at] = est_mulk64(x->u_sub, c->u_mean);
    x->v_ring[at] = v_mean;
    x->run = (x->sub_ok != 0u) ? (x->run + 1u) : 0u;
    if (x->run == 0u) {
        x->fresh = 1u;
    }
    {   /* the rotor's travel: at rest within one count (the sensor's jitter) */
        int64_t th_lim = (int64_t)c->th_k;
        uint32_t rest = 0u;
        if ((x->x_sub >= -th_lim) && (x->x_sub <= th_lim)) {
            rest = 1u;
        }
        est_batch_step(s, c, v_mean, rest, x->u_ring[at], est_mulk64(x->u_mom, c->u_mom));
    }
    x->ring_at = (at >= n) ? 0u : (at + 1u);   /* the rings hold n + 1 sub-periods */
    oldest = x->ring_at;                        /* n sub-periods ago */
    if (x->run > n) {
        int64_t sum = 0;
        uint32_t i;
        for (i = 0u; i <= n; i++) {
            sum += x->u_ring[i];
        }
        sum -= fx_asr64((int64_t)x->u_ring[oldest] + x->u_ring[at], 1u);
        rls_update(s, c, v_mean - x->v_ring[oldest], q31_sat(sum), v_mean);
        x->run = n + 1u;
    }
    x->u_sub = 0;
    x->u_mom = 0;
    x->x_sub = 0;
    x->blk = 0u;
    x->sub_ok = 1u;
    s->batch.sub_free = 1u;
}

/* The sub-rate: sums per sub-period, a ring of rls_window + 1 of them, the update when the last
 * rls_window + 1 sub-periods were all informative (moving, no brake or its hold-off, no slip).
 * The speed of a sub-period is its mean wheel speed from the rotor's travel (as the batch
 * start's), not the last block's PLL speed: that speed's noise is nearly white from block to
 * block (14 mm/s rms per block, 2.6 mm/s in the mean of 20; the travel's mean has a fraction
 * of a count's, 1.5 mm/s rms, and neither the PLL's lag nor its standstill gate), and the
 * window's acceleration z is a difference of two such speeds. The difference of two sub-period
 * means n sub-periods apart is the acceleration weighted by a trapezoid (ramps of one sub-period
 * at both ends): the regressor is the drive force's mean under the same trapezoid, the n - 1
 * sub-periods between in full and the two ends in half. */
static void rls_block(est_state_t *s, const obs_est_calib_t *c, int32_t u, int64_t dth,
                      uint32_t informative, uint32_t free)
{
    est_mass_t *x = &s->mass;
    x->u_sub += u;
    x->u_mom += (int64_t)u * (int32_t)x->blk;
    x->x_sub += dth;
    if (informative == 0u) {
        x->sub_ok = 0u;
    }
    if (free == 0u) {
        s->batch.sub_free = 0u;
    }
    x->blk++;
    if (x->blk >= c->rls_decim) {
        sub_end(s, c);
    }
}

/* The sub-rate's block: informative while moving, not slipping, not braking and past the brake's
 * and the slip's hold-offs; the batch start's sub-periods free of slip and brake. */
void est_mass_step(est_state_t *s, const obs_est_calib_t *c, const est_blk_t *b)
{
    est_brake_t *bk = &s->brake;
    uint32_t informative = 0u;
    if ((b->v > c->v_move) && (s->vx.slip == 0u) && (s->slip.tyre_hold == 0u) &&
        (bk->braking == 0u) && (bk->hold == 0u)) {
        informative = 1u;
    }
    if (bk->hold > 0u) {
        bk->hold--;
        if (bk->hold == 0u) {
            /* the grade went on changing while it was frozen: let it move fast again */
            s->mass.p2 = c->p2_init;
        }
    }
    rls_block(s, c, b->fm - b->fair, b->dth, informative,
              ((s->vx.slip == 0u) && (s->slip.tyre_hold == 0u) && (bk->braking == 0u)) ? 1u : 0u);
}
