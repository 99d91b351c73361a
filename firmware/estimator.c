/* The estimators (estimator.h, docs/estimator.md) in fixed point: init, reset, and the block's
 * order across the seams (est_internal.h). Runs in the background task once per block (1 kHz at
 * the defaults): the vx filter, the brake force and the outputs; every rls_decim blocks (50 Hz)
 * the mass and grade RLS. Formats are in estimator.h. Divisions: none per block; four per RLS
 * update (the two gains, the mass and its inverse), 64 by 32 bits; during the first launch's
 * batch start one more per RLS period (two at its end). Here too the constant factors' one
 * out-of-line product (est_mulk, est_internal.h). */
#include <stddef.h>
#include "est_internal.h"

#if defined(__GNUC__) && defined(__OPTIMIZE_SIZE__)
__attribute__((noinline)) int32_t est_mulk(int32_t x, est_k_t f)
{
    return fx_mul_asr_sat(x, f.k, f.sh);
}
#endif

int32_t est_mulk64(int64_t x, est_k_t f)
{
    return fx_mul64_asr_sat(x, f.k, f.sh);
}

void estimator_reset(est_state_t *s, const obs_calib_t *cal)
{
    est_vx_t *x = &s->vx;
    est_mass_t *ms = &s->mass;
    est_brake_t *bk = &s->brake;
    est_slip_t *t = &s->slip;
    uint32_t i;
    x->v = 0;
    x->d = 0;
    x->a_last = 0;
    bk->d_ref = 0;
    ms->phi_lp = 0;
    ms->z_lp = 0;
    ms->u_sub = 0;
    ms->u_mom = 0;
    for (i = 0u; i <= EST_WINDOW_MAX; i++) {
        ms->u_ring[i] = 0;
        ms->v_ring[i] = 0;
    }
    for (i = 0u; i < 2u; i++) {
        x->snap_v[i] = 0;
        x->snap_d[i] = 0;
        x->snap_a[i] = 0;
        x->snap_n[i] = 0u;
    }
    ms->ring_at = 0u;
    ms->run = 0u;
    ms->fresh = 1u;
    ms->sub_ok = 1u;
    ms->blk = 0u;
    bk->hold = 0u;
    x->coast = 0u;
    ms->updates = 0u;
    x->rest = 0u;
    bk->x2_lp = 0;
    bk->x2_0 = 0;
    bk->x2_k = 0;
    bk->bx = 0;
    bk->to_cmd = EST_ONE_Q29;
    bk->braking = 0u;
    x->slip = 0u;
    t->spin = 0u;
    s->batch.phase = 0u;
    s->batch.sub_free = 1u;
    ms->x_sub = 0;
    x->th_prev = 0u;
    x->th_seen = 0u;
    t->ft = 0;
    t->fz = 0;
    t->a_car = 0;
    t->tyre_hold = 0u;
    t->wheel = EST_ONE_Q30;
    t->r_slip = 0u;
    t->steep = 0u;
    t->ahead = 0u;
    for (i = 0u; i < (2u * EST_AW_WIN); i++) {
        t->aw_ring[i] = 0;
    }
    t->aw_at = 0u;
    t->aw_s1 = 0;
    t->aw_s0 = 0;
    x->tr_n = 0u;
    for (i = 0u; i < EST_VX_MEAN; i++) {
        x->vx_ring[i] = 0;
    }
    x->vx_at = 0u;
    x->vx_sum = 0;
    s->sw = (est_switch_t){ 0u, 0u, 0u, 0u, 0u, 0, 0u, 0u, 0u };
    s->watch = (est_watch_t){ 0u, 0u, 0u, 0u, 0u, 0, 0, 0u, 0u };
    if (s->ok != 0u) {
        const obs_est_calib_t *c = &cal->est;
        ms->x1 = c->x1_init;   /* m0 / (m0 + dm): m = m0 */
        ms->x2 = c->x2_init;
        ms->p1 = c->p1_init;
        ms->p2 = c->p2_init;
        est_set_mass(ms, c);
        ms->gs = c->gs_init;   /* as the reset results say, not x2 M / m - g mu rounded */
        t->m_slip = ms->m;
        bk->x2_lp = (int64_t)ms->x2 * EST_WIDE;
        est_flux_reset(&s->flux, &cal->flux);
    } else {   /* a refused or disabled calibration (or NULL) is not read */
        ms->x1 = 0;
        ms->x2 = 0;
        ms->p1 = 0;
        ms->p2 = 0;
        ms->m = 0;
        ms->mm = 0;
        ms->ratio = 0;
        ms->gs = 0;
        t->m_slip = 0;
        ms->inv_mm.k = 0;
        ms->inv_mm.sh = 0u;
        s->flux.x = 0;
        s->flux.n = 0u;
        s->flux.inv_del = EST_ONE_Q30;
        s->flux.last = 0;
        s->flux.k = 0;
        s->flux.k_next = 0;
    }
    est_batch_begin(&s->batch, ms, 0, 0);
}

void estimator_init(est_state_t *s, const obs_calib_t *c)
{
    s->ok = 0u;
    if ((c != NULL) && (c->est.enable != 0u)) {
        s->ok = 1u;
    }
    estimator_reset(s, c);
}

/* The drive force (F) of the block's torque sum and rotor speed, with the motor's viscous loss:
 * the gearbox passes G eta of the net torque while the motor drives, G / eta while it
 * regenerates (the power, net torque times speed, below 0), so that the force at G eta is
 * then 1 / eta^2 too small (8-17 % at eta 0.92-0.96; fd_regen is exactly 1 at eta = 1). The
 * rotating parts (dm) are on the motor's side of the gear: what accelerates them passes it
 * too, so the car weighs m + eta dm driving and m + dm / eta regenerating; the model's m + dm
 * holds with the force plus (1 - eta) dm a (dm_mot, or dm_regen), at the last block's a. */
static int32_t drive_force(const obs_est_calib_t *c, int32_t tm_sum, int32_t wm, int32_t a)
{
    int32_t fd = est_mulk(tm_sum, c->fd_tm) - est_mulk(wm, c->fd_wm);
    int32_t dm = c->dm_mot;
    if (((fd < 0) && (wm > 0)) || ((fd > 0) && (wm < 0))) {
        fd = est_mulk(fd, c->fd_regen);
        dm = c->dm_regen;
    }
    return fd + fx_mul_asr_sat(dm, a, EST_A_SH);
}

/* estimator_block's work, for an accepted and enabled calibration: the seams in their order. */
static void block_run(est_state_t *s, const obs_est_calib_t *c, int32_t tm_sum, int32_t wm,
                      uint32_t brake, uint32_t theta_cnt, est_result_t *r)
{
    est_blk_t b;   /* every field set before the first seam reads it: 0 those set later */
    b.wm = wm;
    b.brake = brake;
    b.spun = 0u;
    b.st = 0u;
    b.amod = 0;
    b.ax = 0;
    b.fb = 0;
    b.fb_out = 0;
    b.dth = est_travel(&s->vx, c, wm, theta_cnt);

    /* Forces (F) and speeds (V) of the block: drive force with the gear's losses, wheel
     * speed, drag at the fused speed; the model's acceleration with the estimated mass, and
     * grade and rolling (x2; moving forward, the filter holds vx >= 0). */
    b.fd = drive_force(c, tm_sum, wm, s->vx.a_last);
    b.vm = est_mulk(wm, c->v_wm);
    b.fm = b.fd;
    b.v = fx_hi32(s->vx.v);
    b.fair = est_mulk(fx_mul_asr_sat(b.v, q31_abs_sat(b.v), EST_V_SH), c->air);
    b.d = fx_hi32(s->vx.d);
    est_switch_step(s, c, &b);
    if (c->slip_k.k != 0) {
        est_slip_block(s, c, &b);
    }
    est_vx_travel(&s->vx, b.dth);
    b.amod = est_mulk(b.fm - b.fair, s->mass.inv_mm) - s->mass.x2;

    est_vx_step(s, c, &b);
    est_brake_step(s, c, &b);
    est_mass_step(s, c, &b);
    est_out_step(s, c, &b, r);
    s->vx.a_last = b.ax;
}

void estimator_block(est_state_t *s, const obs_calib_t *cal, est_acc_t *acc, est_result_t *r)
{
    int32_t tm_sum = acc->tm;
    acc->tm = 0;
    s->brake.to_cmd = (acc->tm_k > 0) ? q31_sat(((int64_t)cal->tm_k_iq * EST_ONE_Q29) / acc->tm_k)
                                      : EST_ONE_Q29;
    if (s->ok != 0u) {
        const int32_t k_was = s->flux.k;
        block_run(s, &cal->est, tm_sum, acc->wm, acc->brake, acc->theta, r);
        est_flux_step(&s->flux, cal, acc, r);
        if ((k_was == 0) && (s->flux.k != 0)) {   /* the torque leaves the params' flux */
            est_mass_rescale(s, &cal->est, cal->tm_k_iq, s->flux.k);
        }
    }
}
