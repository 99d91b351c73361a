/* The estimators (estimator.h, docs/estimator.md) in fixed point. Runs in the background task
 * once per block (1 kHz at the defaults): the vx Kalman filter, the brake force and the outputs;
 * every rls_decim blocks (50 Hz) the mass and grade RLS. Formats are in estimator.h. Divisions:
 * none per block; four per RLS update (the two gains, the mass and its inverse), 64 by 32 bits;
 * during the first launch's batch start one more per RLS period (two at its end). */
#include "estimator.h"

typedef char batch_ref_is_its_shift[(EST_BATCH_REF == (1u << EST_BATCH_REF_SH)) ? 1 : -1];
typedef char vx_mean_half_is_its_half[((2u * (uint32_t)EST_VX_MEAN_HALF) == EST_VX_MEAN) ? 1 : -1];

/* While braking the disturbance is the brake force, which rises and falls within a second:
 * the filter's loop runs twice as fast there (K1 x 2, K2 x 4: natural frequency x 2, the same
 * damping), so that the brake force lags less. Measured with make score: the brake force's
 * RMS 0.3-2.3 points of its peak lower on every cycle, ax RMS +0.002-0.005 m/s^2. */
#define EST_BRAKE_K1_GAIN 2
#define EST_BRAKE_K2_GAIN 4

/* The tyre's slip (Q30) above which mass and grade do not learn, and a launch's spin goes on
 * coasting (block_run): near the tyre's peak the slip follows the force ever more steeply
 * (ds/dr = (peak / C) / (1 - r^2), r = Ft / (peak Fz)), so the car's speed is only as good as
 * Ft and Fz there. 1/16 = 6.25 %: r = 0.73 at C 15, where 1 % of r is 0.1 % of the speed. */
#define EST_SLIP_LEARN 0x04000000

/* The driven axle's load for the slip is at the mass low-passed by 2^-11 per block (about 2 s
 * at 1 kHz; block_run). */
#define EST_SLIP_MASS_SH 11u

/* y = floor(x k / 2^sh), saturated to int32 (calib.h est_k_t). Not inlined where the build
 * optimizes for size (the targets build this background file -Os): inlined at its 33 uses it
 * cost the G474 image 2.1 KB (25 384 -> 23 280 B, within the 24 KB); called it costs 73-77
 * instructions a block (make bench-target's US06 60 s, estimator_block min / median / max:
 * 734 / 835 / 2353 -> 808 / 912 / 2425). The host's -O2 inlines it: 7 instructions a sample
 * of the replay (callgrind), 1.5 % of the whole PWM task's. */
#if defined(__GNUC__) && defined(__OPTIMIZE_SIZE__)
__attribute__((noinline))
#endif
static int32_t mulk(int32_t x, est_k_t f)
{
    return q31_sat(fx_asr64((int64_t)x * f.k, f.sh));
}

/* a b / 2^sh, saturated to int32. */
static int32_t mul_sh(int32_t a, int32_t b, unsigned sh)
{
    return q31_sat(fx_asr64((int64_t)a * b, sh));
}

static int32_t clamp32(int32_t x, int32_t lo, int32_t hi)
{
    return (x < lo) ? lo : ((x > hi) ? hi : x);
}

static int32_t abs32(int32_t x)
{
    return q31_abs_sat(x);
}

/* 2^n, n <= 62, without a shift of a signed value (fixed.h). */
static int64_t pow2(uint32_t n)
{
    int64_t p = 1;
    uint32_t i;
    for (i = 0u; i < n; i++) {
        p *= 2;
    }
    return p;
}

/* y = floor(x k / 2^sh) for a 64-bit x (a sub-period's sum: up to rls_decim blocks of an
 * int32), saturated to int32, exact and without overflowing the product: x = hi 2^s0 + lo with
 * s0 = min(sh, 32) and 0 <= lo < 2^s0, so x k / 2^sh = (hi k + lo k / 2^s0) / 2^(sh - s0). For
 * s0 = 32, |hi| < 2^31; for s0 = sh, a |hi| beyond int32 saturates the result anyway. */
static int32_t mulk64(int64_t x, est_k_t f)
{
    uint32_t s0 = (f.sh < 32u) ? f.sh : 32u;
    int64_t hi = fx_asr64(x, s0);
    uint64_t lo_u = (uint64_t)x & ((1ULL << s0) - 1U);   /* x mod 2^s0 */
    int64_t lo = (int64_t)lo_u;
    int64_t t = ((int64_t)q31_sat(hi) * f.k) + fx_asr64(lo * f.k, s0);
    return q31_sat(fx_asr64(t, f.sh - s0));
}


/* The tyre's slip at the last block's driven tyre force Ft and axle load Fz (est_state_t ft,
 * fz), and from it the car's speed over the wheel's, *f, and the wheel's over the car's, *fi
 * (Q30). The params' tyre mu = peak tanh(C slip / peak) gives the slip s = (peak / C)
 * atanh(Ft / (peak Fz)), and the slip ratio (vw - vx) / max(vw, vx) vx = vw (1 - s) driving,
 * vw / (1 + s) braking (s < 0); the other way round 1 / (1 - s) = 1 + s + s^2 (s^3 left out:
 * 0.2 % at 12 %), 1 + s. Beyond 63/64 of the peak the curve is too steep to invert: its last
 * entry, s = 0.16 at C 15 and peak 1, is kept. One division (32 bits). Returns |s| (Q30). */
#if defined(__GNUC__)
__attribute__((noinline))   /* its frame apart from the block's (each <= 128 B) */
#endif
static int32_t slip_factor(const est_state_t *s, const obs_est_calib_t *c, int32_t *f, int32_t *fi,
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
    uint32_t a = (uint32_t)abs32(s->ft), p = (uint32_t)q31_sat((int64_t)mulk(s->fz, c->slip_pk));
    uint32_t r = 32767u, i, sh = 8u;
    int32_t at, sl, sq;
    if (s->fz <= 0) {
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
        r = (a * 32768u) / p;   /* Q15 */
    } else {
        /* at or beyond the peak */
    }
    i = r >> 9u;
    if (i >= 63u) {
        at = atanh_q12[63];
    } else {
        int32_t lo = atanh_q12[i], hi = atanh_q12[i + 1u];
        uint32_t du = (uint32_t)hi - (uint32_t)lo;   /* hi > lo >= 0 */
        uint32_t step = (du * (r & 511u)) >> 9u;
        at = lo + (int32_t)step;
    }
    sl = mulk(at, c->slip_k);
    sq = mul_sh(sl, sl, 30u);
    if (s->ft >= 0) {
        *f = 0x40000000 - sl;
        *fi = 0x40000000 + sl + sq;
    } else {
        *f = 0x40000000 + sl + sq;
        *fi = 0x40000000 - sl;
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
static void tyre_force(est_state_t *s, const obs_est_calib_t *c, int32_t target, int32_t v)
{
    int32_t fi = s->wheel;
    uint32_t r_q15 = s->r_slip;
    /* 1 - r^2 (Q15), at least its value at 63/64 of the peak (slip_factor's last), so that a
     * force at the peak can move */
    uint32_t one_r2 = 32768u - ((r_q15 * r_q15) >> 15u);
    /* Q8 N s: Tb k (at most 256 N s, so that a 2^15 of it fits) and dm v fi^2 (v >= 0) */
    int32_t tbk, dmv = mul_sh(mul_sh(mul_sh(c->dm, v, 16u), fi, 30u), fi, 30u);
    uint32_t g = 32768u;   /* Q15: Tb / (tau + Tb) */
    if (one_r2 < 1016u) {
        one_r2 = 1016u;
    }
    tbk = clamp32(mul_sh(mulk(s->fz, c->slip_tbc), (int32_t)one_r2, 15u), 0, 0xFFFF);
    dmv = clamp32(dmv, 0, 0x7FFF0000);
    if ((tbk + dmv) > 0) {
        uint32_t t = (uint32_t)tbk;
        g = (t * 32768u) / (t + (uint32_t)dmv);   /* 32 bits: below 2^31 + 2^16 */
    }
    s->ft = q31_sat((int64_t)s->ft + fx_asr64((int64_t)(target - s->ft) * (int32_t)g, 15u));
}

/* The car's speed and travel (V, turn32) from the wheel's, at the slip of the last block's tyre
 * force (slip_factor); s->wheel and s->r_slip for tyre_force. Near the tyre's peak (slip beyond
 * EST_SLIP_LEARN) and brake_hold_s after it (the slip's transient), mass and grade wait
 * (tyre_hold), and a batch start running is over with what it has: started again it would
 * begin mid-drive, on a smooth change of the torque where its mass is poorly told apart from
 * the grade, and the slip's error there (1-2 cm/s) read the mass at a bound
 * (estimator_tyre_slip's bench: 2900 kg at 20 m/s). The RLS learns on. */
static void slip_speed(est_state_t *s, const obs_est_calib_t *c, int32_t *vm, int64_t *dth)
{
    int32_t f;
    int32_t sl = slip_factor(s, c, &f, &s->wheel, &s->r_slip);
    s->steep = 0u;
    if (sl > EST_SLIP_LEARN) {
        s->steep = 1u;
        s->tyre_hold = c->hold_blocks;
    } else if (s->tyre_hold > 0u) {
        s->tyre_hold--;
    } else {
        /* grip */
    }
    if ((s->tyre_hold > 0u) && (s->batch == 1u)) {
        s->batch = 2u;
    }
    *vm = mul_sh(*vm, f, 30u);
    *dth = fx_asr64(*dth * f, 30u);
}

/* The wheel's acceleration (A) from the rotor's travel dth (turn32) of this block: the travel
 * over the last EST_AW_WIN blocks less that over the EST_AW_WIN before, two exact means of the
 * speed EST_AW_WIN blocks apart (a count is 75 um of road at the defaults: 0.2 m/s^2 rms with
 * 16 blocks of 1 ms, the estimate lagging 16 ms). */
static int32_t wheel_accel(est_state_t *s, const obs_est_calib_t *c, int64_t dth)
{
    uint32_t at = s->aw_at, mid = (at + EST_AW_WIN) & ((2u * EST_AW_WIN) - 1u);
    s->aw_s0 += s->aw_ring[mid] - s->aw_ring[at];
    s->aw_s1 += dth - s->aw_ring[mid];
    s->aw_ring[at] = dth;
    s->aw_at = (at + 1u) & ((2u * EST_AW_WIN) - 1u);
    return mulk64(s->aw_s1 - s->aw_s0, c->aw_th);
}

/* The car's travel dth (turn32) of this block into the last EST_VX_MEAN blocks' sum (as
 * wheel_accel's). */
static void vx_travel(est_state_t *s, int64_t dth)
{
    s->vx_sum += dth - s->vx_ring[s->vx_at];
    s->vx_ring[s->vx_at] = dth;
    s->vx_at = (s->vx_at + 1u) & (EST_VX_MEAN - 1u);
}

/* From the RLS unknowns x1 = m0 / M (M = m + dm) and x2 = (m / M) g (mu + sin(grade)): M and
 * its inverse (a factor from F to A, k = 2^(24 + sh) / M, sh from the calibration so that k <
 * 2^31 down to the lightest mass the bounds allow), m, and g sin(grade) = x2 M / m - g mu. The
 * mass ratio M / m is Q28 (three divisions; only when x1 moved). */
static void set_mass(est_state_t *s, const obs_est_calib_t *c)
{
    s->mm = q31_sat(((int64_t)c->m0 * 0x10000000LL) / s->x1);
    s->m = s->mm - c->dm;
    s->inv_mm.sh = c->inv_m_sh;
    s->inv_mm.k = q31_sat(pow2(24u + c->inv_m_sh) / s->mm);
    s->ratio = q31_sat(((int64_t)s->mm * 0x10000000LL) / s->m);
}

static void set_grade(est_state_t *s, const obs_est_calib_t *c)
{
    s->gs = clamp32(mul_sh(s->x2, s->ratio, 28u) - c->gmu, -c->gs_max, c->gs_max);
}

/* A batch from the sub-period of first moment m on (batch_step), with the mass now as its
 * prior. */
static void batch_begin(est_state_t *s, int32_t m, int32_t v0)
{
    s->bj = 0u;
    s->b_v0 = v0;
    s->b_x2 = s->x2;
    s->b_psi = 0;
    s->b_phi = m;
    s->b_vr = 0;
    s->b_pr = 0;
    s->b_x1 = s->x1;
    s->b_pp = 0;
    s->b_pw = 0;
    s->b_pt = 0;
    s->b_tw = 0;
    s->b_tt = 0;
}

void estimator_reset(est_state_t *s, const obs_calib_t *cal)
{
    uint32_t i;
    s->v = 0;
    s->d = 0;
    s->d_ref = 0;
    s->phi_lp = 0;
    s->z_lp = 0;
    s->u_sub = 0;
    s->u_mom = 0;
    for (i = 0u; i <= EST_WINDOW_MAX; i++) {
        s->u_ring[i] = 0;
        s->v_ring[i] = 0;
    }
    for (i = 0u; i < 2u; i++) {
        s->snap_v[i] = 0;
        s->snap_d[i] = 0;
        s->snap_a[i] = 0;
        s->snap_n[i] = 0u;
    }
    s->ring_at = 0u;
    s->run = 0u;
    s->fresh = 1u;
    s->sub_ok = 1u;
    s->blk = 0u;
    s->hold = 0u;
    s->coast = 0u;
    s->updates = 0u;
    s->rest = 0u;
    s->x2_lp = 0;
    s->x2_0 = 0;
    s->x2_k = 0;
    s->bx = 0;
    s->braking = 0u;
    s->slip = 0u;
    s->spin = 0u;
    s->batch = 0u;
    s->sub_free = 1u;
    s->x_sub = 0;
    s->th_prev = 0u;
    s->th_seen = 0u;
    s->ft = 0;
    s->fz = 0;
    s->a_car = 0;
    s->tyre_hold = 0u;
    s->wheel = 0x40000000;
    s->r_slip = 0u;
    s->steep = 0u;
    s->ahead = 0u;
    for (i = 0u; i < (2u * EST_AW_WIN); i++) {
        s->aw_ring[i] = 0;
    }
    s->aw_at = 0u;
    s->aw_s1 = 0;
    s->aw_s0 = 0;
    s->tr_n = 0u;
    for (i = 0u; i < EST_VX_MEAN; i++) {
        s->vx_ring[i] = 0;
    }
    s->vx_at = 0u;
    s->vx_sum = 0;
    if (s->ok != 0u) {
        const obs_est_calib_t *c = &cal->est;
        s->x1 = c->x1_init;   /* m0 / (m0 + dm): m = m0 */
        s->x2 = c->x2_init;
        s->p1 = c->p1_init;
        s->p2 = c->p2_init;
        set_mass(s, c);
        s->gs = c->gs_init;   /* as the reset results say, not x2 M / m - g mu rounded */
        s->m_slip = s->m;
        s->x2_lp = (int64_t)s->x2 * 0x100000000LL;
    } else {   /* a refused or disabled calibration (or NULL) is not read */
        s->x1 = 0;
        s->x2 = 0;
        s->p1 = 0;
        s->p2 = 0;
        s->m = 0;
        s->mm = 0;
        s->ratio = 0;
        s->gs = 0;
        s->m_slip = 0;
        s->inv_mm.k = 0;
        s->inv_mm.sh = 0u;
    }
    batch_begin(s, 0, 0);
}

void estimator_init(est_state_t *s, const obs_calib_t *c)
{
    s->ok = 0u;
    if ((observer_calib_ok(c) != 0) && (c->est.enable != 0u)) {
        s->ok = 1u;
    }
    estimator_reset(s, c);
}

/* m g cos(grade) (F) for mass m (M) and sin(grade) s_q30 (Q30), cos = 1 - sin^2 / 2. */
static int32_t static_load(const obs_est_calib_t *c, int32_t m, int32_t s_q30)
{
    int32_t cos_q30 = 0x40000000 - mul_sh(s_q30, s_q30, 31u);
    return mul_sh(mulk(m, c->mg), cos_q30, 30u);
}

/* Mass, grade, no brake: the results of a refused or disabled estimator, and before any block. */
void estimator_result_reset(const obs_calib_t *cal, est_result_t *r)
{
    r->fx_q31 = 0;
    r->ax_q31 = 0;
    r->vx_q31 = 0;
    r->fbrake_q31 = 0;
    if (observer_calib_ok(cal) != 0) {
        const obs_est_calib_t *c = &cal->est;
        int32_t s_q30 = mulk(c->gs_init, c->s_x2);
        int32_t mgc = static_load(c, c->m0, s_q30), fzf = mulk(mgc, c->fz_a2);
        r->fzf_q31 = mulk(fzf, c->o_fz);
        r->fzr_q31 = mulk(mgc - fzf, c->o_fz);
        r->status = OBS_ST_STANDSTILL;
        r->mass_q31 = mulk(c->m0, c->o_m);
        r->grade_q31 = mulk(s_q30, c->o_grade);
    } else {   /* refused (or NULL): all 0, as the observer's outputs */
        r->fzf_q31 = 0;
        r->fzr_q31 = 0;
        r->status = 0u;
        r->mass_q31 = 0;
        r->grade_q31 = 0;
    }
}

/* One scalar RLS step with forgetting lam: the gain's q = p / (lam + phi^2 p) is also the new
 * covariance, bounded to [p_min, p_max]. phi2_p = phi^2 p (P). Returns q (P). */
static int32_t rls_q(int32_t *p, int64_t phi2_p, int32_t lam, int32_t p_min, int32_t p_max)
{
    int64_t den = (int64_t)lam + phi2_p;
    int32_t q = q31_sat(((int64_t)*p * 0x40000000LL) / den);
    *p = clamp32(q, p_min, p_max);
    return q;
}

/* The mass and grade update at the end of a window of rls_window sub-periods, all informative:
 * Vahidi's model integrated over the window Tw, z = x1 phi - x2 with
 *   z   = dv / Tw                  (A, measured: the wheel speed's change)
 *   phi = mean(Fd - Fair) / m0     (A, the regressor: from the torque alone, so noise-free:
 *                                   no errors in the variables)
 * and x1 = m0 / (m + dm), x2 = (m / (m + dm)) g (mu + sin(grade)). The grade updates every
 * time; the mass only when the regressor differs from its recent mean (torque changing). */
static void rls_update(est_state_t *s, const obs_est_calib_t *c, int32_t dv, int32_t u_sum)
{
    const int32_t a_lim = 0x0B000000;   /* |phi|, |z|, |e| <= 11 m/s^2 keep products in range */
    int32_t z = clamp32(mulk(dv, c->z_dv), -a_lim, a_lim);
    int32_t phi = clamp32(mulk(mulk(u_sum, c->u_win), c->phi_u), -a_lim, a_lim);
    int32_t e, q, dphi, dz;

    /* One error for both unknowns, before either moves (Vahidi's multiple forgetting). */
    e = clamp32(z - mul_sh(s->x1, phi, 28u) + s->x2, -a_lim, a_lim);

    /* Mass: on the deviations from the recent means, z - z_lp = x1 (phi - phi_lp) plus the
     * grade's change over the means' span (small): the grade drops out, and the update needs
     * the regressor to deviate (the torque changing: excitation). */
    if (s->fresh != 0u) {
        /* the first update after a gap: the means are of another stretch of road */
        s->phi_lp = phi;
        s->z_lp = z;
        s->fresh = 0u;
    }
    dphi = phi - s->phi_lp;
    dz = z - s->z_lp;
    s->phi_lp += mul_sh(dphi, c->exc_lp, 30u);
    s->z_lp += mul_sh(dz, c->exc_lp, 30u);
    if ((abs32(dphi) > c->exc_min) && (s->batch != 1u)) {   /* the batch start owns x1 meanwhile */
        int64_t phisq = ((int64_t)dphi * dphi) / 16777216;   /* A (Q24 of (m/s^2)^2), < 2^31 */
        int64_t phi2_p = fx_asr64(phisq * s->p1, 24u);       /* P */
        int32_t e1 = clamp32(dz - mul_sh(s->x1, dphi, 28u), -a_lim, a_lim);
        q = rls_q(&s->p1, phi2_p, c->lam1, c->p1_min, c->p1_max);
        /* dx1 (Q28) = q (P) dphi e1 (A * A / 2^24 = A) / 2^26 */
        s->x1 = clamp32(s->x1 + mul_sh(q, mul_sh(dphi, e1, 24u), 26u), c->x1_min, c->x1_max);
        set_mass(s, c);
        if (s->updates < c->conv_updates) {
            s->updates++;
        }
    }

    /* Grade: regressor -1, every informative update. */
    q = rls_q(&s->p2, (int64_t)s->p2, c->lam2, c->p2_min, c->p2_max);
    s->x2 = clamp32(s->x2 - mul_sh(q, e, 30u), -c->x2_max, c->x2_max);
    set_grade(s, c);
}

/* A launch's batch that reads the mass beyond its bounds (batch_solve), with a tyre that slips:
 * the wheel has run away from the car, a spin beyond the tyre's peak where the slip does not
 * follow from the force (as a traction control holds it on ice). The mass and the grade (which
 * the RLS moved meanwhile to explain the wheel) go back to the batch's start, the batch is over
 * (the RLS learns on), and vx restarts at the model's own speed since the start, the start's
 * mean speed plus the prior's x1 Psi less x2 t, and coasts on the model until the wheel agrees
 * with it again (block_run). */
static void batch_spin(est_state_t *s, const obs_est_calib_t *c)
{
    uint32_t blocks = s->bj * c->rls_decim;
    int32_t dv = mul_sh(mulk64(s->b_psi, c->psi_a), s->b_x1, 22u);   /* Q10 -> V */
    int64_t dx2 = fx_asr64((int64_t)s->b_x2 * c->kv_tb * (int32_t)blocks, 32u);
    int64_t v = (int64_t)s->b_v0 + dv - dx2;   /* V */
    s->x1 = s->b_x1;
    s->x2 = s->b_x2;
    set_grade(s, c);
    s->v = 0;
    if (v > 0) {
        s->v = v * 0x100000000LL;
    }
    s->d = 0;
    s->slip = 1u;
    s->coast = 0u;
    s->spin = 1u;
    s->batch = 2u;
}

/* The batch's least squares of x1 with its prior (the mass at the batch's start): of
 *   w_j = x1 Psi_j - x2' t_j,   w, Psi in Q10 m/s, t in half sub-periods (batch_step),
 * eliminating x2' (grade and rolling, constant over the launch) by the normal equations:
 *   x1 = (Stt Spw - Spt Stw + lam x1_0) / (Stt Spp - Spt^2 + lam),  lam = batch_lam Stt
 * in exact integers: |Psi|, |w| <= 2^15, |t| <= 400 and at most 200 sub-periods give
 * Spp < 2^37.6, Spt < 2^30.5, Stt < 2^23.4, so each product is below 2^61; lam < 2^45.4
 * (batch_lam <= 2^22), and lam x1_0 is taken in two halves of x1_0 (Q28 < 2^31: below 2^62.4).
 * One division, and at the batch's end one more:
 * the mass's RLS covariance then starts from p1_init lam / (the batch's whole weight). */
static void batch_solve(est_state_t *s, const obs_est_calib_t *c, uint32_t last)
{
    int64_t lam = (int64_t)c->batch_lam * s->b_tt;
    int64_t xh = fx_asr64(s->b_x1, 14u), xl = s->b_x1 - (xh * 16384);
    int64_t den = (s->b_tt * s->b_pp) - (s->b_pt * s->b_pt);
    int64_t num = (s->b_tt * s->b_pw) - (s->b_pt * s->b_tw);
    const int64_t lim = 0x400000000LL;   /* 2^34: |x1| < 64 at the end (clamped after) */
    uint32_t done = last;
    lam = (lam < 1) ? 1 : lam;
    num += fx_asr64(lam * xh, 14u) + fx_asr64(lam * xl, 28u);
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
    s->x1 = q31_sat((num * 268435456) / den);
    if ((c->slip_k.k != 0) && (s->b_v0 < c->v_move) &&
        ((s->x1 < c->x1_min) || (s->x1 > c->x1_max))) {
        batch_spin(s, c);
        done = 0u;
    }
    s->x1 = clamp32(s->x1, c->x1_min, c->x1_max);
    set_mass(s, c);
    if (done != 0u) {
        int32_t q = q31_sat((lam * 1073741824) / den);   /* P: the prior's share, <= 1 */
        s->p1 = clamp32(mul_sh(c->p1_init, q, 30u), c->p1_min, c->p1_max);
        s->batch = 2u;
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
 * mass 1.3 % heavy; a 3 % grade's deceleration through the held sub-period, 8 mm/s, +3.7 %. */
#if defined(__GNUC__)
__attribute__((noinline))   /* its frame (the solve's 64-bit sums) apart from the block's (each <= 128 B) */
#endif
static void batch_step(est_state_t *s, const obs_est_calib_t *c, int32_t v_mean, uint32_t rest,
                       int32_t u, int32_t m)
{
    const int64_t lim = 0x8000;   /* Q10: 32 m/s (batch_solve's bounds) */
    const int64_t n_ref = (int64_t)EST_BATCH_REF;
    if ((c->batch_n == 0u) || (s->batch > 1u)) {
        /* off, or done */
    } else if ((s->sub_free != 0u) &&
               ((s->batch == 0u) || ((rest != 0u) && (s->bj <= (EST_BATCH_REF + 1u))))) {
        batch_begin(s, m, v_mean);   /* a start, or still at rest: the start moves on to here */
        s->batch = 1u;
    } else if ((s->sub_free == 0u) || (rest != 0u)) {
        /* cut short (a brake, a slip, a stop): the next free sub-period starts it again */
        s->batch = 0u;
    } else {
        s->bj++;
        s->b_psi += ((int64_t)s->b_phi + u) - m;
        s->b_phi = m;
        if (s->bj < 2u) {
            /* the car may set off in it: not part of the reference */
        } else if (s->bj <= (EST_BATCH_REF + 1u)) {
            s->b_vr += v_mean;
            s->b_pr += s->b_psi;
        } else {
            /* deviations from the reference's means (sums of 2^EST_BATCH_REF_SH); w Q16 -> Q10 */
            int64_t w = fx_asr64(((int64_t)v_mean * n_ref) - s->b_vr, EST_BATCH_REF_SH + 6u);
            int32_t psi32 = fx_asr32(mulk64((s->b_psi * n_ref) - s->b_pr, c->psi_a),
                                     EST_BATCH_REF_SH);
            int64_t psi = psi32;
            int64_t t = (2 * (int64_t)s->bj) - (n_ref + 3);   /* 2 (j - mean ref j) */
            uint32_t last = 0u;
            if (s->bj >= c->batch_n) {
                last = 1u;
            }
            if ((w > lim) || (w < -lim) || (psi >= lim) || (psi <= -lim)) {
                last = 1u;   /* beyond the sums' bounds: the batch ends with what it has */
            } else {
                s->b_pp += psi * psi;
                s->b_pw += psi * w;
                s->b_pt += psi * t;
                s->b_tw += w * t;
                s->b_tt += t * t;
            }
            batch_solve(s, c, last);
        }
    }
}

/* The filter's snapshots (est_state_t.snap_*): this block's model acceleration into both sums,
 * and at a sub-period's end (not while slipping) a new snapshot. */
static void snap_block(est_state_t *s, const obs_est_calib_t *c, int32_t amod)
{
    uint32_t i;
    for (i = 0u; i < 2u; i++) {
        s->snap_a[i] = q31_sat((int64_t)s->snap_a[i] + amod);
        s->snap_n[i]++;
    }
    if (((s->blk + 1u) >= c->rls_decim) && (s->slip == 0u)) {
        s->snap_v[1] = s->snap_v[0];
        s->snap_d[1] = s->snap_d[0];
        s->snap_a[1] = s->snap_a[0];
        s->snap_n[1] = s->snap_n[0];
        s->snap_v[0] = s->v;
        s->snap_d[0] = fx_hi32(s->d);
        s->snap_a[0] = 0;
        s->snap_n[0] = 0u;
    }
}

/* The sub-rate: sums per sub-period, a ring of rls_window + 1 of them, the update when the last
 * rls_window + 1 sub-periods were all informative (moving, no brake or its hold-off, no slip).
 * The speed of a sub-period is its mean wheel speed from the rotor's travel (as the batch
 * start's), not the last block's PLL speed: that speed's noise is nearly white from block to
 * block (14 mm/s rms per block, 2.6 mm/s in the mean of 20; the travel's mean has a fraction
 * of a count's, 1.5 mm/s rms, and neither the PLL's lag nor its standstill gate), and the
 * window's acceleration z is a difference of two such speeds. The difference of two sub-period means n sub-periods apart is the acceleration weighted by a
 * trapezoid (ramps of one sub-period at both ends): the regressor is the drive force's mean
 * under the same trapezoid, the n - 1 sub-periods between in full and the two ends in half. */
static void rls_block(est_state_t *s, const obs_est_calib_t *c, int32_t u, int64_t dth,
                      uint32_t informative, uint32_t free)
{
    s->u_sub += u;
    s->u_mom += (int64_t)u * (int32_t)s->blk;
    s->x_sub += dth;
    if (informative == 0u) {
        s->sub_ok = 0u;
    }
    if (free == 0u) {
        s->sub_free = 0u;
    }
    s->blk++;
    if (s->blk >= c->rls_decim) {
        uint32_t n = c->rls_window, at = s->ring_at, oldest;
        int32_t v_mean = mulk64(s->x_sub, c->v_th);
        s->u_ring[at] = mulk64(s->u_sub, c->u_mean);
        s->v_ring[at] = v_mean;
        s->run = (s->sub_ok != 0u) ? (s->run + 1u) : 0u;
        if (s->run == 0u) {
            s->fresh = 1u;
        }
        {   /* the rotor's travel: at rest within one count (the sensor's jitter) */
            int64_t th_lim = (int64_t)c->th_k;
            uint32_t rest = 0u;
            if ((s->x_sub >= -th_lim) && (s->x_sub <= th_lim)) {
                rest = 1u;
            }
            batch_step(s, c, v_mean, rest, s->u_ring[at],
                       mulk64(s->u_mom, c->u_mom));
        }
        s->ring_at = (at >= n) ? 0u : (at + 1u);   /* the rings hold n + 1 sub-periods */
        oldest = s->ring_at;                        /* n sub-periods ago */
        if (s->run > n) {
            int64_t sum = 0;
            uint32_t i;
            for (i = 0u; i <= n; i++) {
                sum += s->u_ring[i];
            }
            sum -= fx_asr64((int64_t)s->u_ring[oldest] + s->u_ring[at], 1u);
            rls_update(s, c, v_mean - s->v_ring[oldest], q31_sat(sum));
            s->run = n + 1u;
        }
        s->u_sub = 0;
        s->u_mom = 0;
        s->x_sub = 0;
        s->blk = 0u;
        s->sub_ok = 1u;
        s->sub_free = 1u;
    }
}

/* Series brake blending (brake_blending = 1): the friction brakes act only while the
 * regeneration brakes at a limit, the force m regen_decel (at the estimated mass) or the power
 * regen_power, each less the margin. fd is the block's drive force (F), v the fused speed (V);
 * the power compares as -fd v (F V = Q24 W), without a division. */
static uint32_t regen_at_limit(const est_state_t *s, const obs_est_calib_t *c, int32_t fd,
                               int32_t v)
{
    int32_t f_lim = mulk(s->m, c->regen_m);
    int32_t fb = q31_sat(-(int64_t)fd);
    uint32_t at = 0u;
    if ((f_lim > 0) && (fb >= f_lim)) {
        at = 1u;
    }
    if ((c->regen_w > 0) && (fx_asr64((int64_t)fb * v, 24u) >= c->regen_w)) {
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
    int32_t dx = mul_sh(v, c->kv_tb, 24u);   /* this block's distance */
    if ((s->braking != 0u) && (was_braking == 0u)) {
        s->x2_0 = s->x2;
        s->x2_k = s->x2 - fx_hi32(s->x2_lp);
        s->bx = 0;
    }
    /* crawling or stopped (v <= v_move), the grade is not followed (the RLS is gated too) */
    if ((v > c->v_move) && (s->braking != 0u)) {
        int32_t r;
        s->bx = (s->bx > (c->carry_max - dx)) ? c->carry_max : (s->bx + dx);
        r = q31_sat(fx_asr64((int64_t)s->bx * c->carry_inv, 16u));   /* distance / X0, Q16 */
        s->x2 = clamp32(q31_sat((int64_t)s->x2_0 + fx_asr64((int64_t)s->x2_k * r, 16u)),
                        -c->x2_max, c->x2_max);
        set_grade(s, c);
    }
    if (v > c->v_move) {
        int32_t step = clamp32(q31_sat(fx_asr64((int64_t)dx * c->carry_inv, 16u)), 0, 65536);
        s->x2_lp += (int64_t)(s->x2 - fx_hi32(s->x2_lp)) * step * 65536;
    }
}

/* estimator_block's work, for an accepted and enabled calibration. */
static void block_run(est_state_t *s, const obs_est_calib_t *c, int32_t tm_sum, int32_t wm,
                      uint32_t brake, uint32_t theta_cnt, est_result_t *r)
{
    uint32_t st = 0u, informative, sw, was_braking, spun = 0u, th = theta_cnt * c->th_k;
    int32_t fd, fm, vm, v, fair, amod, d, ax, fb = 0, fb_out, fx, s_q30, mgc, fzf;
    int64_t dth = 0;

    /* The rotor's travel since the last block: the angle's difference modulo one turn, around
     * the travel the rotor speed predicts (beyond 3 140 rad/s, half a turn per 1 ms block, the
     * difference alone would alias; the prediction is within a few counts of the travel). */
    if (s->th_seen != 0u) {
        int64_t pred = fx_asr64((int64_t)wm * c->th_wm.k, c->th_wm.sh);
        dth = pred + fx_wrap_diff(th, s->th_prev + (uint32_t)(uint64_t)pred);
        if (s->tr_n < (2u * EST_AW_WIN)) {
            s->tr_n++;   /* after a reset the windows fill before they are read */
        }
    }
    s->th_prev = th;
    s->th_seen = 1u;

    /* Forces (F) and speeds (V) of the block: drive force with the motor's viscous loss, wheel
     * speed, drag at the fused speed; the model's acceleration with the estimated mass, and
     * grade and rolling (x2; moving forward, the filter holds vx >= 0). */
    fd = mulk(tm_sum, c->fd_tm) - mulk(wm, c->fd_wm);
    vm = mulk(wm, c->v_wm);
    fm = fd;
    if (c->slip_k.k != 0) {
        /* The tyre's slip: the car's speed and travel are the wheel's less it. The car is
         * driven by the tyre's force (tyre_force), and the rotating parts turn with the
         * wheel, not with the car: as a rigid driveline (the model's m + dm) it is driven by
         * Ft + dm a, which is Fd but for the slip's share, dm a s, and for what the rotating
         * parts give back or take while the slip changes. */
        int32_t aw = wheel_accel(s, c, dth);
        if ((s->ahead != 0u) && (s->braking == 0u) && (brake == EST_BRAKE_RELEASED) &&
            (s->tr_n >= (2u * EST_AW_WIN))) {
            /* A spin (the wheel turning apart from the car; the friction brakes known off, as
             * a brake would slow the wheel apart from the drive): the params' tyre curve need
             * not hold (leaving ice the force steps with the road's mu at the same slip, 1 to
             * 5.9 kN within a millisecond on make run-slip's drive), but the rotating parts'
             * balance does: the tyre takes what the drive does not put into the wheel's
             * acceleration, at most the curve's peak. */
            int32_t pk = mulk(s->fz, c->slip_pk);
            pk = (pk < 0) ? 0 : pk;
            s->ft = clamp32(fd - mul_sh(c->dm, aw, 24u), -pk, pk);
            spun = 1u;
        }
        slip_speed(s, c, &vm, &dth);
        fm = s->ft + mul_sh(c->dm, s->a_car, 24u);
    }
    vx_travel(s, dth);
    v = fx_hi32(s->v);
    fair = mulk(mul_sh(v, abs32(v), 16u), c->air);
    amod = mulk(fm - fair, s->inv_mm) - s->x2;
    d = fx_hi32(s->d);

    if ((wm == 0) && (v <= c->v_stop)) {
        /* At rest: the car is held (static friction, brake); nothing to fuse or integrate. */
        s->v = 0;
        s->slip = 0u;
        s->spin = 0u;
        s->ahead = 0u;
        s->coast = 0u;
        if (s->rest < c->rest_blocks) {
            s->rest++;
        }
        ax = 0;
    } else if (s->v == 0) {
        s->rest = 0u;
        /* Setting off (the rotor speed has left the PLL's standstill gate): start at the wheel
         * speed. No update of d: around the gate the speed flickers between 0 and the gate's
         * value, and each innovation would wind d up while vx is reset at rest. */
        s->v = (int64_t)vm * 0x100000000LL;
        ax = amod + d;
    } else {
        int64_t vp = s->v + (((int64_t)amod + d) * c->kv_tb);
        int32_t innov = vm - fx_hi32(vp);
        uint32_t spin = 0u;
        if (s->spin != 0u) {
            /* the launch's spin goes on while the wheel runs more than 1/16 ahead of the model
             * or its tyre is beyond EST_SLIP_LEARN (on dry road near the peak after the ice);
             * the rotating parts' balance gives the tyre's force while the wheel is ahead and
             * for the 2 EST_AW_WIN blocks after (its acceleration's window catching up), the
             * curve (tyre_force) from there on */
            if (innov > fx_asr32(fx_hi32(vp), 4u)) {
                s->ahead = 2u * EST_AW_WIN;
                spin = 1u;
            } else if (s->ahead > 0u) {
                s->ahead--;
            } else {
                /* the curve explains the wheel */
            }
            if (s->steep != 0u) {
                spin = 1u;
            }
        }
        if ((abs32(innov) > c->v_gate) || (spin != 0u)) {
            /* The wheel is not the car's speed (spin or lock): coast on the model, and give
             * up after coast_max blocks (the model has lost it: restart at the wheel). The
             * wheel has misled the filter for some blocks already: at the first such block,
             * go back to the filter of two sub-periods ago and coast from there. */
            if (s->slip == 0u) {
                s->d = (int64_t)s->snap_d[1] * 0x100000000LL;
                vp = s->snap_v[1] + ((int64_t)s->snap_a[1] * c->kv_tb) +
                     ((int64_t)s->snap_d[1] * (int32_t)s->snap_n[1] * c->kv_tb);
            }
            s->slip = 1u;
            s->coast++;
            if ((s->coast > c->coast_max) && (spin == 0u)) {
                vp = (int64_t)vm * 0x100000000LL;
                s->coast = 0u;
            }
        } else {
            s->slip = 0u;
            s->spin = 0u;
            s->ahead = 0u;
            s->coast = 0u;
            int64_t k1 = c->k1_q32, k2 = c->k2_q24;
            if (s->braking != 0u) {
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
            if (s->tr_n >= EST_VX_MEAN) {
                innov = fx_asr32(mulk64(s->vx_sum * (int64_t)c->rls_decim, c->v_th),
                                 EST_VX_MEAN_SH) -
                        fx_hi32(vp - ((((int64_t)amod + d) * c->kv_tb) * EST_VX_MEAN_HALF));
            }
            vp += (int64_t)innov * k1;
            s->d += (int64_t)innov * k2 * 65536;
        }
        s->v = (vp < 0) ? 0 : vp;
        ax = amod + fx_hi32(s->d);
    }
    snap_block(s, c, amod);

    /* The friction brake: what the deceleration needs beyond the model, from the disturbance.
     * With the switch, the disturbance before the press is the model's own error, kept aside
     * and restored at the release. Without it, an unexplained deceleration beyond brake_det
     * reads as braking (less than that reads as grade). With series blending, below the
     * regeneration's limits the friction brakes are off whatever the switch says: the model is
     * then complete, and mass and grade go on updating through the regenerative braking. */
    sw = brake;
    was_braking = s->braking;
    if ((c->blend != 0u) && (regen_at_limit(s, c, fd, v) == 0u)) {
        sw = EST_BRAKE_RELEASED;
    }
    if (sw != EST_BRAKE_UNKNOWN) {
        if ((sw == EST_BRAKE_PRESSED) && (s->braking == 0u)) {
            s->d_ref = d;
            s->braking = 1u;
        } else if ((sw != EST_BRAKE_PRESSED) && (s->braking != 0u)) {
            s->d = (int64_t)s->d_ref * 0x100000000LL;
            s->braking = 0u;
            ax = amod + s->d_ref;
        } else {
            /* unchanged */
        }
    } else {
        int32_t dn = fx_hi32(s->d);
        s->d_ref = 0;
        if ((s->braking == 0u) && (dn < -c->brake_det)) {
            s->braking = 1u;
        } else if ((s->braking != 0u) && (dn > -(c->brake_det / 2))) {
            s->braking = 0u;
        } else {
            /* unchanged */
        }
    }
    if (s->braking != 0u) {
        fb = -mul_sh(s->mm, fx_hi32(s->d) - s->d_ref, 24u);
        fb = (fb < 0) ? 0 : fb;
        s->hold = c->hold_blocks;
        st |= OBS_ST_BRAKING;
    }
    fb_out = fb;
    if (s->v == 0) {
        /* At rest the brakes hold the car against what the static rolling friction leaves of
         * the drive and grade forces (EQUATIONS.md "Standstill"), at the last moving mass and
         * grade: backwards always (the driver's or a hill-hold brake), forwards while the pedal
         * is pressed (else the car sets off). Only once the car has been at rest for
         * rest_blocks: the crawl into a stop reads as rest in the speed gate. The tyre force
         * Fx stays the drive's there, as the closed forms'. */
        int32_t f_free = fd - mul_sh(s->m, s->gs, 24u), f_static = mul_sh(s->m, c->gmu, 24u);
        fb_out = 0;
        if (s->rest >= c->rest_blocks) {
            if (f_free < -f_static) {
                fb_out = -f_free - f_static;
            } else if ((brake == EST_BRAKE_PRESSED) && (f_free > f_static)) {
                fb_out = f_free - f_static;
            } else {
                /* static rolling friction holds it */
            }
        }
        fb = 0;
        st &= ~OBS_ST_BRAKING;
        if (fb_out > 0) {
            st |= OBS_ST_BRAKING;
        }
    }

    grade_carry(s, c, v, was_braking);

    /* The sub-rate: mass and grade. */
    informative = 0u;
    if ((v > c->v_move) && (s->slip == 0u) && (s->tyre_hold == 0u) && (s->braking == 0u) &&
        (s->hold == 0u)) {
        informative = 1u;
    }
    if (s->hold > 0u) {
        s->hold--;
        if (s->hold == 0u) {
            /* the grade went on changing while it was frozen: let it move fast again */
            s->p2 = c->p2_init;
        }
    }
    rls_block(s, c, fm - fair, dth, informative,
              ((s->slip == 0u) && (s->tyre_hold == 0u) && (s->braking == 0u)) ? 1u : 0u);

    /* Outputs: Fx the tyre force (drive less the rotating parts' inertia less the brake), the
     * axle loads from it with the estimated mass and grade (cos = 1 - sin^2 / 2). */
    fx = fd - mul_sh(c->dm, ax, 24u) - fb;
    if (c->slip_k.k != 0) {
        /* the tyre's force (tyre_force), driven by the model's acceleration and the friction
         * brake's (not ax: through the model error in the disturbance the slip would feed
         * back on itself, ax lower, Fx and the slip higher; at rest 0, as ax). The friction
         * brakes act on the car, not through the tyre, but the wheel slows with the car
         * (without the brake's share the tyre's braking slip read 0.15 points high on make
         * run-slip's stop at 2 m/s^2, vx 0.02 m/s high). */
        int32_t a_t = (s->v == 0) ? 0 : (amod - mulk(fb, s->inv_mm));
        if (spun == 0u) {
            tyre_force(s, c, fd - mul_sh(c->dm, mul_sh(a_t, s->wheel, 30u), 24u), v);
        }
        s->a_car = a_t;
        fx = s->ft - fb;
    }
    s_q30 = mulk(s->gs, c->s_x2);
    mgc = static_load(c, s->m, s_q30);
    fzf = mulk(mgc, c->fz_a2) - mulk(fx, c->fz_h);
    if (c->slip_k.k != 0) {
        /* the driven axle's load at the mass low-passed over EST_SLIP_MASS_SH blocks: the
         * slip's share of the speed scales with 1 / Fz, and a step of the mass would step the
         * speed the RLS reads its next accelerations from (a mass 7 % lighter, 0.03 m/s at 20 m/s
         * and 2 % slip within a window: the RLS read the car ever lighter) */
        int32_t mg_s;
        s->m_slip += fx_asr32(s->m - s->m_slip, EST_SLIP_MASS_SH);
        mg_s = static_load(c, s->m_slip, s_q30);
        s->fz = mulk(mg_s, c->fz_a2) - mulk(fx, c->fz_h);
        if (c->slip_rear != 0u) {
            s->fz = mg_s - s->fz;
        }
    }
    v = fx_hi32(s->v);
    r->fx_q31 = mulk(fx, c->o_f);
    r->fzf_q31 = mulk(fzf, c->o_fz);
    r->fzr_q31 = mulk(mgc - fzf, c->o_fz);
    r->ax_q31 = mulk(ax, c->o_ax);
    r->vx_q31 = mulk(v, c->o_vx);
    r->mass_q31 = mulk(s->m, c->o_m);
    r->grade_q31 = mulk(s_q30, c->o_grade);
    r->fbrake_q31 = mulk(fb_out, c->o_fb);
    if (s->v == 0) {
        st |= OBS_ST_STANDSTILL;
    }
    if (s->slip != 0u) {
        st |= OBS_ST_WHEEL_SLIP;
    }
    if (s->updates >= c->conv_updates) {
        st |= OBS_ST_EST_CONVERGED;
    }
    r->status = st;
}

void estimator_block(est_state_t *s, const obs_calib_t *cal, est_acc_t *acc, est_result_t *r)
{
    int32_t tm_sum = acc->tm;
    acc->tm = 0;
    if (s->ok != 0u) {
        block_run(s, &cal->est, tm_sum, acc->wm, acc->brake, acc->theta, r);
    }
}
