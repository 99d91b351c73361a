/* The estimator's outputs (docs/estimator.md): Fx, Fzf, Fzr, ax, vx re-based on the estimated
 * mass, grade and brake force, with mass, grade and brake force themselves, in the output
 * formats (est_result_t), and the results before any block (estimator_result_reset). */
#include <stddef.h>
#include "est_internal.h"

/* cos = 1 - sin^2 / 2. */
int32_t est_static_load(const obs_est_calib_t *c, int32_t m, int32_t s_q30)
{
    int32_t cos_q30 = EST_ONE_Q30 - fx_mul_asr_sat(s_q30, s_q30, EST_Q30_SH + 1u);
    return fx_mul_asr_sat(est_mulk(m, c->mg), cos_q30, EST_Q30_SH);
}

/* Mass, grade, no brake: the results of a refused or disabled estimator, and before any block. */
void estimator_result_reset(const obs_calib_t *cal, est_result_t *r)
{
    r->fx_q31 = 0;
    r->ax_q31 = 0;
    r->vx_q31 = 0;
    r->fbrake_q31 = 0;
    if (cal != NULL) {
        const obs_est_calib_t *c = &cal->est;
        int32_t s_q30 = est_mulk(c->gs_init, c->s_x2);
        int32_t mgc = est_static_load(c, c->m0, s_q30), fzf = est_mulk(mgc, c->fz_a2);
        r->fzf_q31 = est_mulk(fzf, c->o_fz);
        r->fzr_q31 = est_mulk(mgc - fzf, c->o_fz);
        r->status = OBS_ST_STANDSTILL;
        r->mass_q31 = est_mulk(c->m0, c->o_m);
        r->grade_q31 = est_mulk(s_q30, c->o_grade);
    } else {   /* refused (or NULL): all 0, as the observer's outputs */
        r->fzf_q31 = 0;
        r->fzr_q31 = 0;
        r->status = 0u;
        r->mass_q31 = 0;
        r->grade_q31 = 0;
    }
}

/* Outputs: Fx the tyre force (drive less the rotating parts' inertia less the brake; with the
 * tyre model est_slip_fx), the axle loads from it with the estimated mass and grade (cos = 1 -
 * sin^2 / 2). */
void est_out_step(est_state_t *s, const obs_est_calib_t *c, est_blk_t *b, est_result_t *r)
{
    const est_mass_t *ms = &s->mass;
    int32_t fx = b->fd - fx_mul_asr_sat(c->dm, b->ax, EST_A_SH) - b->fb;
    int32_t s_q30, mgc, fzf, v;
    if (c->slip_k.k != 0) {
        fx = est_slip_fx(s, c, b);
    }
    s_q30 = est_mulk(ms->gs, c->s_x2);
    mgc = est_static_load(c, ms->m, s_q30);
    fzf = est_mulk(mgc, c->fz_a2) - est_mulk(fx, c->fz_h);
    if (c->slip_k.k != 0) {
        est_slip_load(&s->slip, c, ms->m, fx, s_q30);
    }
    v = fx_hi32(s->vx.v);
    r->fx_q31 = est_mulk(fx, c->o_f);
    r->fzf_q31 = est_mulk(fzf, c->o_fz);
    r->fzr_q31 = est_mulk(mgc - fzf, c->o_fz);
    r->ax_q31 = est_mulk(b->ax, c->o_ax);
    r->vx_q31 = est_mulk(v, c->o_vx);
    r->mass_q31 = est_mulk(ms->m, c->o_m);
    r->grade_q31 = est_mulk(s_q30, c->o_grade);
    r->fbrake_q31 = est_mulk(b->fb_out, c->o_fb);
    if (s->vx.v == 0) {
        b->st |= OBS_ST_STANDSTILL;
    }
    if (s->vx.slip != 0u) {
        b->st |= OBS_ST_WHEEL_SLIP;
    }
    if (ms->updates >= c->conv_updates) {
        b->st |= OBS_ST_EST_CONVERGED;
    }
    r->status = b->st | est_watch_status(&s->watch);
}
