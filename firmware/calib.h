/* The observer's calibration: every constant of the per-sample arithmetic, computed once in
 * double by the calibration compiler (host_sim/model/calibgen.c) and stored in flash. The firmware
 * only multiplies and adds; docs/signals.md lists every field with its format and the full
 * scale of every signal.
 *
 * Integrity: `crc32` is crc32_ieee() over all bytes before it (offsetof(obs_calib_t, crc32)),
 * `version` must be OBS_CALIB_VERSION and `size` sizeof(obs_calib_t); calib_check() (below)
 * checks all three and the ranges. The layout has no padding before `crc32` (checked at
 * compile time in calib.c), so the bytes the host sums are the bytes the target sums: both are
 * little-endian with 8-byte-aligned int64_t (x86-64, ARM EABI, RISC-V ilp32). Bump the
 * version whenever a field changes meaning or place.
 *
 * Units used below: "turn32" = 2^-32 of a turn (the angle format); "per sample" = per PWM
 * period Ts. "FS(x)" = the full scale of signal x (obs_scales_t), the value Q31 1.0 stands
 * for; W = wm * |wm| has the full scale FS(wm)^2. */
#ifndef CALIB_H
#define CALIB_H

#include <stdint.h>
#include "fixed.h"

#define OBS_CALIB_VERSION 9u   /* 9: obs_est_calib_t sw_* (the brake switch's faults), watch_*
                                 * (the RLS's self-watch); obs_flux_calib_t (the flux estimator);
                                 * obs_fmap_t (the flux map) */

/* Every Q31 output below is y_q31 = 4 hi32(acc) = acc / 2^30 (truncated to a multiple of 4 LSB:
 * an error < 2^-29 of its full scale) of a 64-bit accumulator of Q30 factors times Q31 signals
 * (or Q31 factors times Q30 signals): one SMULL/SMLAL per term and one shift. */

/* A closed form as two factors, Q30 (|k| < 2): the rows of obs_calib_t.lin.
 *   a_cf (24):          acf_q31 = 4 hi32(acf_k0 + k1 * tm_q31 + k2 * w_q30)
 *   Tw (12), Tas (19),
 *   Fx (20):            y_q31   = 4 hi32(k1 * tm_q31 + k2 * acf_q31)
 * (Tw, Tas and Fx are Tm and dwm = (G/Rw) a_cf combined, so they need no constant.) */
typedef struct {
    q31_t k1;     /* per Tm: dy/dTm * FS(Tm) / FS(y) * 2^30 */
    q31_t k2;     /* a_cf: per W, dy/dW * FS(wm)^2 / FS(ax) * 2^31; others: per a_cf,
                     dy/da_cf * FS(ax) / FS(y) * 2^30 */
} obs_lin_t;

#define OBS_LIN_AX  0u
#define OBS_LIN_TW  1u
#define OBS_LIN_TAS 2u
#define OBS_LIN_FX  3u
#define OBS_LIN_N   4u

/* A constant factor of the estimators (est_internal.h est_mulk): y = floor(x k / 2^sh), for
 * |scale| < 2^30, with k = scale 2^sh rounded and sh the largest that keeps |k| < 2^30 (the
 * calibration compiler picks it), so that every factor keeps about 29 significant bits. */
typedef struct {
    int32_t k;
    uint32_t sh;
} est_k_t;

/* The estimators' constants (docs/estimator.md; formats of firmware/estimator.h: V = Q16 m/s,
 * A = Q24 m/s^2, F = Q8 N, M = Q8 kg, P = Q30). All 32-bit, so no padding. */
typedef struct {
    uint32_t enable;         /* [estimator] enable: 0 = the paper's open closed forms only */
    uint32_t decim;          /* PWM samples per block N (BG_TASK_DECIM): the sums are of N */
    est_k_t fd_tm;           /* drive force F from the block's sum of tm_q31 >> 5: (G eta / Rw)
                                32 / N FS(Tm) 2^-31 2^8 */
    est_k_t fd_wm;           /* its viscous part, F per wm_q31: (G eta / Rw) Bm FS(wm) 2^-23 */
    est_k_t fd_regen;        /* F per F: 1 / eta^2, the drive force (at G eta) while the motor
                                regenerates, when the gearbox passes G / eta */
    int32_t dm_mot;          /* M: (1 - eta) dm, the rotating parts' inertia the gear's loss
                                takes while the motor drives */
    int32_t dm_regen;        /* M: (1 - 1 / eta) dm, while it regenerates */
    est_k_t v_wm;            /* wheel speed V per wm_q31: Rw / G FS(wm) 2^-15 */
    est_k_t air;             /* air drag F per V^2 (Q16 of m^2/s^2): kair 2^-8 */
    int32_t kv_tb;           /* block period Tb 2^24: v (Q48) += a (A) kv_tb */
    int32_t k1_q32;          /* Kalman gain of vx, K1 2^32 (K1 < 0.5) */
    int32_t k2_q24;          /* Kalman gain of the disturbance, K2 2^24, 1/s */
    int32_t gmu;             /* A: g mu_x, the rolling term */
    int32_t x1_init;         /* Q28: m0 / (m0 + dm) */
    int32_t x2_init;         /* A: (m0 / (m0 + dm)) g (mu + sin(phi)), phi the params' road angle */
    int32_t x2_max;          /* A: g (mu + sin(0.5 rad)), x2's bound */
    int32_t gs_init;         /* A: g sin(phi) */
    int32_t gs_max;          /* A: g sin(0.5 rad), the grade's bound */
    int32_t m0;              /* M: the params' mass m0 */
    int32_t dm;              /* M: delta-m of (17) with m0 */
    int32_t x1_min, x1_max;  /* Q28: m0 / (m_max + dm), m0 / (m_min + dm), the mass bounds */
    uint32_t inv_m_sh;       /* 1 / (m + dm) is the factor (2^(24 + sh) / M, sh) */
    int32_t v_gate;          /* V: |wheel - predicted speed| beyond this is spin or lock */
    int32_t v_move;          /* V: RLS only above this speed */
    int32_t v_stop;          /* V: at rest when wm = 0 and vx below this */
    uint32_t coast_max;      /* blocks: after this long coasting, vx restarts at the wheel's */
    uint32_t rls_decim;      /* blocks per RLS update (the sub-rate) */
    uint32_t rls_window;     /* RLS updates per window (the integrated model's span), <= 16 */
    uint32_t hold_blocks;    /* blocks the RLS stays frozen after a brake */
    int32_t lam1, lam2;      /* P: forgetting of mass and grade, per RLS update */
    int32_t p1_min, p1_max, p1_init;   /* P: mass covariance bounds and start */
    int32_t p2_min, p2_max, p2_init;   /* P: grade covariance bounds and start */
    int32_t exc_lp;          /* P: low-pass factor of the recent means, 1 - exp(-T / rls_mean_s) */
    int32_t exc_min;         /* A: the regressor must differ from its mean by this for mass */
    est_k_t trend_k;         /* A per A V (A m/s): rls_mean_s / grade_carry_m, the grade's change
                                over the recent means' lag from its slope over distance (0: none) */
    uint32_t batch_n;        /* RLS periods of the first launch's batch least squares (0: off) */
    int32_t batch_lam;       /* (Q10 m/s)^2: its prior's weight, (speed noise / prior sd)^2, <= 2^22 */
    est_k_t psi_a;           /* Q10 m/s per F sub-period: Tsub 2^2 / m0 (the regressor's integral) */
    est_k_t u_mom;           /* F per F: 1 / rls_decim^2 (a sub-period's first moment, as a mean) */
    uint32_t th_k;           /* turn32 per angle count, angle_k: the wheel's travel from the angle */
    est_k_t th_wm;           /* turn32 of rotor travel per block per wm_q31: FS(wm) Tb / pi */
    est_k_t v_th;            /* V per turn32 of rotor travel in a sub-period: its mean wheel speed,
                                2 pi Rw / G / Tsub 2^-16 */
    uint32_t conv_updates;   /* informative mass updates until "converged" */
    int32_t brake_det;       /* A: switch unknown: an unexplained deceleration beyond this */
    int32_t carry_inv;       /* Q16 of 1 / grade_carry_m (per m; 0: the grade frozen under a brake) */
    int32_t carry_max;       /* Q16 m: grade_carry_max_m */
    uint32_t rest_blocks;    /* blocks at rest before the holding force is reported */
    uint32_t blend;          /* [estimator] brake_blending: friction only at the regen limits */
    est_k_t regen_m;         /* F per M: the regeneration's force limit per mass, brake.regen_decel
                                (1 - margin) (0: none) */
    int32_t regen_w;         /* W: its power limit, brake.regen_power (1 - margin) (0: none) */
    est_k_t z_dv;            /* A per V over the window: 2^8 / Tw */
    est_k_t u_mean;          /* F per F: 1 / rls_decim (sub-period mean) */
    est_k_t u_win;           /* F per F: 1 / rls_window (window mean) */
    est_k_t phi_u;           /* A per F: 2^16 / m0 */
    est_k_t mg;              /* F per M: g */
    est_k_t s_x2;            /* Q30 sin(grade) per A: 2^6 / g */
    est_k_t fz_a2;           /* F per F: a2 / (a1 + a2) */
    est_k_t fz_h;            /* F per F: h / (a1 + a2) */
    est_k_t o_vx, o_ax, o_f, o_fz, o_m, o_fb;   /* outputs: Q31 of their full scale per
                                                   V, A, F, F, M, F */
    est_k_t o_grade;         /* Q31 of FS(grade) per Q30 sin(grade) */
    est_k_t slip_k;          /* Q30 slip per Q12 atanh: tyre.peak_mu / slip_stiffness 2^18
                                (k = 0: ideal grip, the wheel speed is the car's) */
    est_k_t slip_pk;         /* F per F: tyre.peak_mu (the driven axle's load to its peak force) */
    est_k_t slip_tbc;        /* F per F: Tb slip_stiffness (the tyre force's lag, Q8 N s per F) */
    uint32_t slip_rear;      /* tyre.driven_axle: 0 front, 1 rear */
    est_k_t aw_th;           /* A per turn32: the wheel's acceleration from the rotor's travel over
                                EST_AW_WIN blocks less that over the EST_AW_WIN before, 2 pi Rw / G
                                / (EST_AW_WIN Tb)^2 2^-8 */
    /* The brake-light switch's plausibility (est_switch.c) and the RLS's self-watch
     * (est_watch.c). */
    uint32_t sw_pressed_blocks;   /* blocks pressed while accelerating on the drive: stuck pressed */
    uint32_t sw_stops;       /* friction stops read with the switch released: stuck released */
    uint32_t sw_sig_blocks;  /* blocks of friction signature that make a stop of it */
    uint32_t sw_edge_w;      /* blocks one edge of the switch adds to the chatter bucket */
    uint32_t sw_edge_max;    /* the bucket beyond this (the blocks of one second): chatter */
    int32_t watch_e;         /* A: an RLS error beyond this is implausible */
    uint32_t watch_n;        /* RLS updates a condition stands before the reset; the grade
                                updates a reset grade waits before it is valid again */
    int32_t watch_lp;        /* P: the residual's low-pass factor, 1 - exp(-1 / watch_n) */
} obs_est_calib_t;

/* The flux estimator's constants (firmware/est_flux.c, docs/estimator.md "The magnet's flux";
 * formats: V = Q16 volt, I = Q16 ampere, L = Q24 Wb, K = Q16 degC, wm = wm_q31). All 32-bit. */
typedef struct {
    uint32_t period;         /* pwm_period_cnt: the compare count of duty 1 */
    est_k_t v_dc;            /* V per DC-link count: vdc_full_scale_v / 2^vdc_adc_bits 2^16 */
    est_k_t v_pole;          /* V per (2 cnt - period) V: 1 / (2 period), the pole voltage */
    est_k_t v_dt;            /* V per V of the DC link: dead_time_s switching_hz, the dead time's loss */
    int32_t v_drop;          /* V: device_drop_v */
    est_k_t i_q15;           /* I per id_q15 / iq_q15: FS(i) 2^16 / 2^15 */
    est_k_t rs;              /* V per I: rs_ohm at rs_ref_temp_c */
    int32_t rs_t;            /* K: rs_ref_temp_c */
    int32_t rs_a16;          /* Q30 per 1/16 K: rs_temp_coeff_per_k / 16 2^30 */
    est_k_t we;              /* electrical speed Q16 rad/s per wm_q31: FS(wm) P/2 2^-15 */
    est_k_t half_ts;         /* turn32 of electrical angle per wm_q31 in half a PWM period */
    est_k_t ld;              /* L per I: Ld 2^8 */
    int32_t w_gate;          /* wm_q31: the estimate updates at |wm| >= this (back-EMF dominates) */
    int32_t flux0;           /* L: flux_wb, the params' flux at flux_ref_temp_c */
    int32_t flux_min;        /* L: a sample's lower bound (its upper: 2 flux0 - flux_min) */
    int32_t flux_max;        /* L: the torque's flux at most (its factor stays in Q31) */
    uint32_t g_min;          /* Q32: the filter's gain once settled, 1 / (flux_filter_s blocks/s) */
    uint32_t n_est;          /* updates until OBS_ST_FLUX_EST (flux_settle_s of them) */
    est_k_t tm_k;            /* tm_k_iq per L: tm_k_iq / flux0 */
    est_k_t t_per_l;         /* K per L: 1 / (flux_temp_coeff_per_k flux0) */
    int32_t t_ref;           /* K: flux_ref_temp_c */
    int32_t beta16;          /* Q30 per 1/16 K: flux_temp_coeff_per_k / 16 2^30 */
    uint32_t learn;          /* flux_learn_delivery: the first estimate against the winding sensor */
    est_k_t o_flux;          /* Q31 of FS(flux) per L */
    est_k_t o_magnet;        /* Q31 of FS(magnet) per K */
} obs_flux_calib_t;

/* The flux map ([motor] flux_map, docs/signals.md "The flux map"), as the part of Tm beyond
 * the constant model: with Delta-psid = psid - lambda_f - Ld id and Delta-psiq = psiq - Lq iq
 * (motor.flux_wb, ld_h, lq_h), Tm = kT (psid iq - psiq id)
 *    = kT ((lambda_f + Phi) iq + (Ld - Lq) id iq),   Phi = Delta-psid - id Delta-psiq / iq,
 * exactly. The table holds Phi on the map's own grid, in tm_k_iq's unit (kT FS(i) / FS(Tm)
 * 2^31 per Wb) over 2^sh; the background evaluates it once per block (firmware/fluxmap.h), and
 * the observer's factor of iq becomes tm_k_iq + Phi for the block after next. n_id = 0: no
 * map, the factor stays tm_k_iq. */
#define OBS_FMAP_MAX 32u     /* grid points per axis at most (a 31-point axis: -15 .. 15 steps) */
typedef struct {
    uint32_t n_id, n_iq;     /* grid points on the id and iq axes: 0 and 0 (no map), or 2 .. 32 */
    uint32_t sh;             /* the entries' shift: Phi in tm_k_iq's unit = phi 2^sh, 0 .. 16 */
    int16_t id_ax[OBS_FMAP_MAX];   /* id of the grid's rows, Q15 of FS(i), strictly ascending */
    int16_t iq_ax[OBS_FMAP_MAX];   /* iq of its columns, likewise */
    int16_t phi[OBS_FMAP_MAX][OBS_FMAP_MAX];   /* [id row][iq column]; unused entries 0 */
} obs_fmap_t;

typedef struct {
    uint32_t version;        /* OBS_CALIB_VERSION */
    uint32_t size;           /* sizeof(obs_calib_t) */
    int64_t acf_k0;          /* constant of a_cf, -m g (sin(phi) + mu_x) / M / FS(ax) * 2^61 */
    int64_t fzf_k0;          /* constant of Fzf, a2 m g cos(phi) / L / FS(Fz) * 2^61, L = a1 + a2 */
    obs_lin_t lin[OBS_LIN_N];

    /* The 32-bit fields, in the order observer_step reads them (neighbours it reads together
     * load as one LDRD). */

    /* Inputs. */
    uint32_t adc_rail;       /* 2^adc_bits - 2: (uint32_t)(cnt - 1) >= adc_rail <=> at a rail */
    uint32_t adc_k;          /* 2^(18 - adc_bits): 4 i_q15 = cnt * adc_k + adc_off (Q17 current) */
    int32_t adc_off;         /* -2^17, the Q17 current of count 0 (a field, so that it loads with
                                adc_k in one LDRD) */
    uint32_t angle_k;        /* 2^(32 - angle_bits): theta_m in turn32 = cnt * angle_k + angle_half */
    uint32_t angle_half;     /* angle_k / 2: a count stands for the centre of its cell */
    uint32_t pole_pairs;     /* P / 2 */
    int32_t i0_lim_q15;      /* i0 threshold, Q15 of FS(id) (= current full scale) */

    /* Tm (6) = kT (lambda_f iq + (Ld - Lq) id iq), from the exact Q30 products iq * 2^15 and
     * id * iq: tm_q31 = 4 hi32(tm_k_iq * iq * 2^15 + tm_k_idiq * id * iq). */
    q31_t tm_k_iq;           /* kT lambda_f FS(i) / FS(Tm) * 2^31 */
    q31_t tm_k_idiq;         /* kT (Ld - Lq) FS(i)^2 / FS(Tm) * 2^31 */

    /* Angle-tracking PLL (docs/observer.md step 2), in turn32 and turn32 per sample. */
    int32_t pll_ki;          /* Ki Ts^2 2^32: xi (turn32/sample * 2^32) += pll_ki e */
    int32_t pll_kp;          /* Kp Ts 2^32: w = hi32(xi + pll_kp e) */
    int32_t w_max;           /* max_speed Ts, turn32 per sample: both speed limits, the seed's too */
    int32_t w_free;          /* |hi32(xi)| <= w_free: neither speed limit can act this sample,
                                w_max - ceil(pll_kp e_jump / 2^32) - 2 (|e| <= e_jump), >= 0 */
    int32_t w_still;         /* standstill gate: |w| <= w_still reads wm = 0; the largest w
                                below standstill_speed Ts (0 when that is 0: only w = 0) */
    uint32_t wm_shift;       /* wm_q31 = 4 hi32((w << wm_shift) * wm_gain) */
    q31_t wm_gain;           /* 2^(30 - wm_shift) * 2pi / (2^32 Ts) / FS(wm) * 2^31 */

    /* Outputs that follow from another by one product (factors Q30). ww and dwm need none:
     * FS(ww) = FS(wm) / G and FS(dwm) = (G / Rw) FS(ax) exactly, so ww_q31 = wm_q31 and
     * dwm_q31 = acf_q31 (dwm = (G / Rw) a_cf, (18) over (24)). */
    q31_t fzf_k;             /* Fzf = 4 hi32(fzf_k0 + fzf_k * fx_q31): -h / L * FS(Fx) / FS(Fz) */
    uint32_t fz_sum;         /* m g cos(phi) / FS(Fz) * 2^31, modulo 2^32: Fzr = fz_sum - Fzf
                                (one FS for both; the sum may exceed it, the difference never) */

    /* vx (docs/observer.md step 4). */
    int32_t vx_k;            /* FS(ax) Ts / FS(vx) 2^32: vx_acc += vx_k ax_q31, vx_q31 = hi32 */
    int32_t vx_lim;          /* |vx_q31| is held at most this (room for one more step) */

    /* Read on the rare paths only. */
    uint32_t e_jump;         /* jump threshold (max_speed Ts + 4 sensor counts), turn32 */
    q31_t ax_r1;             /* r1 = mu_x m g / M: rolling term of (24), Q31 of FS(ax) */
    q31_t ax_r0;             /* r0 = mu_x m g cos(phi) / M: static threshold, Q31 of FS(ax) */

    /* Rates and sensors, as the params gave them (for the HAL, the diagnosis and the host
     * tools; the step reads the products above). */
    uint32_t adc_shift;      /* 16 - adc_bits: i_q15 = (cnt << adc_shift) - 2^15 */
    uint32_t angle_shift;    /* 32 - angle_bits: cnt << angle_shift is the start of the cell */
    uint32_t pwm_hz;         /* PWM = sampling rate, Hz (rounded to an integer) */
    uint32_t adc_bits;       /* ADC resolution */
    uint32_t angle_bits;     /* angle-sensor resolution, counts per mechanical turn = 2^bits */

    obs_est_calib_t est;     /* the estimators (background task), after all the step reads */
    obs_flux_calib_t flux;   /* the flux estimator (background task) */
    obs_fmap_t fmap;         /* the flux map (background task) */

    uint32_t crc32;          /* crc32_ieee() of every byte before this field */
} obs_calib_t;

/* The calibration a firmware build links: the C file `calib --out-c` writes defines it. */
extern const obs_calib_t obs_calib;

/* What calib_check finds, in the status word's bits (the diagnosis reports them, diag.h; each
 * also sets OBS_ST_INVALID for good). */
#define OBS_ST_CALIB_VERSION  0x00010000u  /* version is not OBS_CALIB_VERSION: refused */
#define OBS_ST_CALIB_CRC      0x00020000u  /* size or CRC-32 wrong (or no calibration): refused */
#define OBS_ST_CALIB_RANGE    0x00040000u  /* a field outside its range (docs/faults.md): refused */
#define OBS_ST_CALIB_ALL (OBS_ST_CALIB_VERSION | OBS_ST_CALIB_CRC | OBS_ST_CALIB_RANGE)

/* The one check of a calibration, run once at init (by pwm_task_init on a board): 0, or the
 * OBS_ST_CALIB_* bits of what is wrong (the version first: a version mismatch is reported as
 * that alone, the other checks would read fields whose meaning has changed). */
uint32_t calib_check(const obs_calib_t *c);

/* The one way to say "accepted": c if calib_check(c) found nothing, else NULL; *st (if not
 * NULL) gets calib_check's bits. Every module's init takes the accepted calibration or NULL
 * (observer_init, diag_init, est_task_init) and checks nothing itself; every step function
 * refuses a calibration other than the one its init accepted. */
const obs_calib_t *calib_accept(const obs_calib_t *c, uint32_t *st);

#endif
