/* What the estimator's files (estimator.h: one per seam) share: the formats' shifts and scales,
 * the constant factors' product, one block's values as they pass from seam to seam, and the
 * seams' entry points, in the order estimator.c's block_run calls them. Not for callers. */
#ifndef EST_INTERNAL_H
#define EST_INTERNAL_H

#include "estimator.h"

/* The formats' fraction bits (estimator.h) and the scales between them. */
#define EST_F_SH 8u                /* F: Q8 N (and M: Q8 kg) */
#define EST_V_SH 16u               /* V: Q16 m/s */
#define EST_A_SH 24u               /* A: Q24 m/s^2; also F / M (Q8 N over Q8 kg) is A / 2^24 */
#define EST_Q28_SH 28u             /* Q28: x1, the mass ratio */
#define EST_Q30_SH 30u             /* Q30: P, sin(grade), the slip's factors */
#define EST_ONE_Q16 65536          /* 1 in Q16 */
#define EST_ONE_Q24 0x1000000      /* 1 in Q24 (1 m/s^2 in A) */
#define EST_ONE_Q28 0x10000000     /* 1 in Q28 */
#define EST_ONE_Q30 0x40000000     /* 1 in Q30 */
#define EST_ONE_Q29 0x20000000     /* 1 in Q29 */
/* 2^32: the fused speed (Q48) and the disturbance (Q56) over V and A; fx_hi32 goes back */
#define EST_WIDE 0x100000000LL
#define EST_WIDE_SH 32u

/* y = floor(x k / 2^sh), saturated to int32 (calib.h est_k_t). Not inlined where the build
 * optimizes for size (the targets build the estimator's files -Os): inlined at its 33 uses it
 * cost the G474 image 2.1 KB (25 384 -> 23 280 B, within the 24 KB); called it costs 73-77
 * instructions a block (make bench-target's US06 60 s, estimator_block min / median / max:
 * 734 / 835 / 2353 -> 808 / 912 / 2425). The host's -O2 inlines it: 7 instructions a sample
 * of the replay (callgrind), 1.5 % of the whole PWM task's. Its one out-of-line copy is
 * estimator.c's. */
#if defined(__GNUC__) && defined(__OPTIMIZE_SIZE__)
int32_t est_mulk(int32_t x, est_k_t f);
#else
static inline int32_t est_mulk(int32_t x, est_k_t f) { return fx_mul_asr_sat(x, f.k, f.sh); }
#endif

/* est_mulk for a 64-bit x (a sub-period's sum: up to rls_decim blocks of an int32; a window's
 * travel): fixed.h fx_mul64_asr_sat, out of line (estimator.c). */
int32_t est_mulk64(int64_t x, est_k_t f);

/* One block's values, from seam to seam (block_run). */
typedef struct {
    int64_t dth;      /* turn32: the rotor's travel this block, then the car's (est_slip_block) */
    int32_t wm;       /* wm_q31: the block's rotor speed */
    int32_t fd;       /* F: the drive force with the motor's viscous loss */
    int32_t vm;       /* V: the wheel's speed, then the car's (est_slip_block) */
    int32_t fm;       /* F: what drives the model (the drive force, or the tyre's and dm a) */
    int32_t v;        /* V: the fused speed at the block's start */
    int32_t fair;     /* F: the air drag at v */
    int32_t amod;     /* A: the model's acceleration */
    int32_t d;        /* A: the disturbance at the block's start */
    int32_t ax;       /* A: the acceleration out */
    int32_t fb;       /* F: the friction brake's force, as the tyre sees it */
    int32_t fb_out;   /* F: the friction brake's force out (at rest: what holds the car) */
    uint32_t brake;   /* EST_BRAKE_*: the switch */
    uint32_t spun;    /* the spin's balance gave the tyre's force (no tyre_force this block) */
    uint32_t st;      /* the status bits so far */
} est_blk_t;

/* est_vx.c: the rotor's travel since the last block (turn32); the car's into the vx filter's
 * mean; the filter's step (b->ax), with its snapshots. */
int64_t est_travel(est_vx_t *x, const obs_est_calib_t *c, int32_t wm, uint32_t theta_cnt);
void est_vx_travel(est_vx_t *x, int64_t dth);
void est_vx_step(est_state_t *s, const obs_est_calib_t *c, est_blk_t *b);

/* est_slip.c: the tyre's slip (and a spin's balance) on the block's speed, travel and force;
 * whether a launch's spin goes on (the vx filter's); the tyre's force out and its axle's load. */
void est_slip_block(est_state_t *s, const obs_est_calib_t *c, est_blk_t *b);
uint32_t est_spin_on(est_slip_t *t, int32_t innov, int32_t v_pred);
int32_t est_slip_fx(est_state_t *s, const obs_est_calib_t *c, const est_blk_t *b);
void est_slip_load(est_slip_t *t, const obs_est_calib_t *c, int32_t m, int32_t fx, int32_t s_q30);

/* est_switch.c: the brake switch's faults; from a fault on, b->brake is unknown and b->st has
 * OBS_ST_FAULT_BRAKE_SWITCH. Before any seam reads the switch, with b->fd, b->v, b->d set. */
void est_switch_step(est_state_t *s, const obs_est_calib_t *c, est_blk_t *b);

/* est_brake.c: whether the regeneration brakes at a limit (series blending) at the drive force
 * fd (F) and speed v (V); the friction brake's force and status (b->fb, b->fb_out, b->st), the
 * grade carried on under it. */
uint32_t est_regen_at_limit(const est_state_t *s, const obs_est_calib_t *c, int32_t fd, int32_t v);
void est_brake_step(est_state_t *s, const obs_est_calib_t *c, est_blk_t *b);

/* est_watch.c: the RLS's self-watch after each update, on its error e (A) and, when the mass
 * updated, the mass's error *e1 (else NULL): the resets and their flag; the status bit. */
void est_watch_rls(est_state_t *s, const obs_est_calib_t *c, int32_t e, const int32_t *e1);
uint32_t est_watch_status(const est_watch_t *w);

/* est_mass.c: the mass's consequences, the grade's; the sub-rate (mass and grade). */
void est_set_mass(est_mass_t *x, const obs_est_calib_t *c);
void est_set_grade(est_mass_t *x, const obs_est_calib_t *c);
void est_mass_rescale(est_state_t *s, const obs_est_calib_t *c, int32_t k_was, int32_t k_now);
void est_mass_step(est_state_t *s, const obs_est_calib_t *c, const est_blk_t *b);

/* est_batch.c: a batch from the sub-period of first moment m on, with the mass now as its
 * prior; the first launch's batch start at a sub-period's end. */
void est_batch_begin(est_batch_t *x, const est_mass_t *ms, int32_t m, int32_t v0);
void est_batch_step(est_state_t *s, const obs_est_calib_t *c, int32_t v_mean, uint32_t rest,
                    int32_t u, int32_t m);

/* est_out.c: m g cos(grade) (F) for mass m (M) and sin(grade) s_q30 (Q30); the results. */
int32_t est_static_load(const obs_est_calib_t *c, int32_t m, int32_t s_q30);
void est_out_step(est_state_t *s, const obs_est_calib_t *c, est_blk_t *b, est_result_t *r);

/* est_flux.c: the flux estimator's reset, and its block (after est_out_step: it adds its
 * status bit to the results'). */
void est_flux_reset(est_flux_t *f, const obs_flux_calib_t *c);
void est_flux_step(est_flux_t *f, const obs_calib_t *cal, const est_acc_t *a, est_result_t *r);

#endif
