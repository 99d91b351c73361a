/* The first launch's batch start (estimator.h est_batch_t, docs/estimator.md): Vahidi's
 * integrated model on the speed itself over the launch's sub-periods, solved in exact integers
 * for the mass with its prior (batch_solve), and a launch whose wheel spins beyond its tyre's
 * curve (batch_spin). It owns the mass's unknown x1 while it runs (est_mass.c). */
#include "est_internal.h"

typedef char batch_ref_is_its_shift[(EST_BATCH_REF == (1u << EST_BATCH_REF_SH)) ? 1 : -1];

#define BATCH_W_SH 10u      /* w and Psi: Q10 m/s */
#define BATCH_HALF_SH 14u   /* x1_0 (Q28) in two halves, so that lam x1_0 fits (batch_solve) */

void est_batch_begin(est_batch_t *x, const est_mass_t *ms, int32_t m, int32_t v0)
{
    x->bj = 0u;
    x->v0 = v0;
    x->x2 = ms->x2;
    x->psi = 0;
    x->phi = m;
    x->vr = 0;
    x->pr = 0;
    x->x1 = ms->x1;
    x->pp = 0;
    x->pw = 0;
    x->pt = 0;
    x->tw = 0;
    x->tt = 0;
}

/* A launch's batch that reads the mass beyond its bounds (batch_solve), with a tyre that slips:
 * the wheel has run away from the car, a spin beyond the tyre's peak where the slip does not
 * follow from the force (as a traction control holds it on ice). The mass and the grade (which
 * the RLS moved meanwhile to explain the wheel) go back to the batch's start, the batch is over
 * (the RLS learns on), and vx restarts at the model's own speed since the start, the start's
 * mean speed plus the prior's x1 Psi less x2 t, and coasts on the model until the wheel agrees
 * with it again (est_vx.c, est_slip.c est_spin_on). */
static void batch_spin(est_state_t *s, const obs_est_calib_t *c)
{
    est_batch_t *x = &s->batch;
    uint32_t blocks = x->bj * c->rls_decim;
    int32_t dv = fx_mul_asr_sat(est_mulk64(x->psi, c->psi_a), x->x1,
                                BATCH_W_SH + EST_Q28_SH - EST_V_SH);   /* Q10 -> V */
    int64_t dx2 = fx_asr64((int64_t)x->x2 * c->kv_tb * (int32_t)blocks, EST_WIDE_SH);
    int64_t v = (int64_t)x->v0 + dv - dx2;   /* V */
    s->mass.x1 = x->x1;
    s->mass.x2 = x->x2;
    est_set_grade(&s->mass, c);
    s->vx.v = 0;
    if (v > 0) {
        s->vx.v = v * EST_WIDE;
    }
    s->vx.d = 0;
    s->vx.slip = 1u;
    s->vx.coast = 0u;
    s->slip.spin = 1u;
    x->phase = 2u;
}

/* The batch's least squares of x1 with its prior (the mass at the batch's start): of
 *   w_j = x1 Psi_j - x2' t_j,   w, Psi in Q10 m/s, t in half sub-periods (est_batch_step),
 * eliminating x2' (grade and rolling, constant over the launch) by the normal equations:
 *   x1 = (Stt Spw - Spt Stw + lam x1_0) / (Stt Spp - Spt^2 + lam),  lam = batch_lam Stt
 * in exact integers: |Psi|, |w| <= 2^15, |t| <= 400 and at most 200 sub-periods give
 * Spp < 2^37.6, Spt < 2^30.5, Stt < 2^23.4, so each product is below 2^61; lam < 2^45.4
 * (batch_lam <= 2^22), and lam x1_0 is taken in two halves of x1_0 (Q28 < 2^31: below 2^62.4).
 * One division, and at the batch's end one more:
 * the mass's RLS covariance then starts from p1_init lam / (the batch's whole weight). */
static void batch_solve(est_state_t *s, const obs_est_calib_t *c, uint32_t last)
{
    est_batch_t *x = &s->batch;
    est_mass_t *ms = &s->mass;
    int64_t lam = (int64_t)c->batch_lam * x->tt;
    int64_t xh = fx_asr64(x->x1, BATCH_HALF_SH), xl = x->x1 - (xh * fx_pow2(BATCH_HALF_SH));
    int64_t den = (x->tt * x->pp) - (x->pt * x->pt);
    int64_t num = (x->tt * x->pw) - (x->pt * x->tw);
    const int64_t lim = 0x400000000LL;   /* 2^34: |x1| < 64 at the end (clamped after) */
    uint32_t done = last;
    lam = (lam < 1) ? 1 : lam;
    num += fx_asr64(lam * xh, BATCH_HALF_SH) + fx_asr64(lam * xl, EST_Q28_SH);
    den = ((den < 0) ? 0 : den) + lam;
    while (den >= 0x8000000000LL) {      /* to den < 2^31, num and lam alike */
        den = fx_asr64(den, 8u);
        num = fx_asr64(num, 8u);
        lam = fx_asr64(lam, 8u);
    }
    while (den >= 0x80000000LL) {
        den = fx_asr64(den, 1u);
        num = fx_asr64(num, 1u);
        lam = fx_asr64(lam, 1u);
    }
    num = (num > lim) ? lim : ((num < -lim) ? -lim : num);
    ms->x1 = q31_sat((num * EST_ONE_Q28) / den);
    if ((c->slip_k.k != 0) && (x->v0 < c->v_move) &&
        ((ms->x1 < c->x1_min) || (ms->x1 > c->x1_max))) {
        batch_spin(s, c);
        done = 0u;
    }
    ms->x1 = fx_clamp32(ms->x1, c->x1_min, c->x1_max);
    est_set_mass(ms, c);
    if (done != 0u) {
        int32_t q = q31_sat((lam * EST_ONE_Q30) / den);   /* P: the prior's share, <= 1 */
        ms->p1 = fx_clamp32(fx_mul_asr_sat(c->p1_init, q, EST_Q30_SH), c->p1_min, c->p1_max);
        x->phase = 2u;
    }
}

/* Vahidi's batch start, at the first launch: the integrated model on the speed itself, over
 * batch_n sub-periods free of slip and brake from the last one at rest (the rotor's travel
 * within a count) before the launch, or from the first free one if the car is rolling.
 * A launch changes its torque too gently for the RLS's deviations from their recent means
 * (HWFET), but its whole span separates x1 (the speed's curvature against the torque's) from
 * the grade (a constant deceleration). A stop, brake or slip ends it early with what it has,
 * and the next start begins it again, with that mass as its prior.
 *
 * The speeds are the sub-periods' mean wheel speeds from the rotor's travel (the angle
 * sensor's counts): exact means, whatever the PLL's standstill gate and lag, so that the batch
 * sees the launch from its first counts, where its torque rises (the PLL's speed leaves its
 * gate 0.2 s later on the FTP-75's first launch). Psi is the regressor's integral under the
 * weights by which two sub-periods' mean speeds differ: a block at position r of D in the
 * earlier one counts r / D, in the later one (D - r) / D, so Psi grows per sub-period by Tsub
 * (m_prev + u - m) / m0, u the sub-period's mean drive force less drag and m its blocks' first
 * moment sum(r u_r) / D^2 (exact at any sub-rate; the RLS's trapezoid is the same for a force
 * linear within its sub-periods).
 *
 * The car sets off somewhere in the start sub-period or the next: until then it is held
 * (static friction, the brake), which the model does not describe, and a count is 75 um of
 * road (a launch's first 15-45 ms). So the speeds and Psi are taken relative to their means
 * over sub-periods 2 .. 1 + EST_BATCH_REF, not to the start's: whatever the model missed before
 * the car moved is the same in every later sub-period, and drops out, and the travel over the
 * reference's span has a fraction of one count's error. Measured before, from the start's own
 * mean speed: the FTP-75's launch sets off 2.4 mm/s into its start, which read 0 and took the
 * mass 1.3 % heavy; a 3 % grade's deceleration through the held sub-period, 8 mm/s, +3.7 %.
 * Its frame (the solve's 64-bit sums) is apart from the block's (each <= 128 B). */
void est_batch_step(est_state_t *s, const obs_est_calib_t *c, int32_t v_mean, uint32_t rest,
                    int32_t u, int32_t m)
{
    est_batch_t *x = &s->batch;
    const int64_t lim = 0x8000;   /* Q10: 32 m/s (batch_solve's bounds) */
    const int64_t n_ref = (int64_t)EST_BATCH_REF;
    if ((c->batch_n == 0u) || (x->phase > 1u)) {
        /* off, or done */
    } else if ((x->sub_free != 0u) &&
               ((x->phase == 0u) || ((rest != 0u) && (x->bj <= (EST_BATCH_REF + 1u))))) {
        /* a start, or still at rest: the start moves on to here */
        est_batch_begin(x, &s->mass, m, v_mean);
        x->phase = 1u;
    } else if ((x->sub_free == 0u) || (rest != 0u)) {
        /* cut short (a brake, a slip, a stop): the next free sub-period starts it again */
        x->phase = 0u;
    } else {
        x->bj++;
        x->psi += ((int64_t)x->phi + u) - m;
        x->phi = m;
        if (x->bj < 2u) {
            /* the car may set off in it: not part of the reference */
        } else if (x->bj <= (EST_BATCH_REF + 1u)) {
            x->vr += v_mean;
            x->pr += x->psi;
        } else {
            /* deviations from the reference's means (sums of 2^EST_BATCH_REF_SH); w Q16 -> Q10 */
            int64_t w = fx_asr64(((int64_t)v_mean * n_ref) - x->vr,
                                 EST_BATCH_REF_SH + (EST_V_SH - BATCH_W_SH));
            int32_t psi32 = fx_asr32(est_mulk64((x->psi * n_ref) - x->pr, c->psi_a),
                                     EST_BATCH_REF_SH);
            int64_t psi = psi32;
            int64_t t = (2 * (int64_t)x->bj) - (n_ref + 3);   /* 2 (j - mean ref j) */
            uint32_t last = 0u;
            if (x->bj >= c->batch_n) {
                last = 1u;
            }
            if ((w > lim) || (w < -lim) || (psi >= lim) || (psi <= -lim)) {
                last = 1u;   /* beyond the sums' bounds: the batch ends with what it has */
            } else {
                x->pp += psi * psi;
                x->pw += psi * w;
                x->pt += psi * t;
                x->tw += w * t;
                x->tt += t * t;
            }
            batch_solve(s, c, last);
        }
    }
}
