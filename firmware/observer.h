/* The powertrain observer: phase currents and rotor angle in, every estimate of EQUATIONS.md
 * out, once per PWM period. See docs/observer.md for the algorithm and docs/signals.md for the
 * table of every signal's format and full scale.
 *
 * Usage: observer_init() once with the accepted calibration (calib_accept, calib.h),
 * observer_step() in the PWM interrupt, observer_reset() to restart the estimates (e.g. after
 * a fault). The caller owns the state; the calibration is const (flash on the target). step
 * calls no HAL and never allocates. */
#ifndef OBSERVER_H
#define OBSERVER_H

#include <stdint.h>
#include "fixed.h"
#include "calib.h"

/* One PWM-period sample, as the converters deliver it. */
typedef struct {
    uint16_t ia_cnt, ib_cnt, ic_cnt;   /* ADC counts, 0 .. 2^adc_bits - 1 (ic_cnt: three_phase only) */
    uint16_t theta_cnt;                /* rotor mechanical angle, counts 0 .. 2^angle_bits - 1 */
    uint16_t three_phase;              /* 1: ic_cnt is valid (zero-sequence check runs), else 0 */
    uint16_t va_cnt, vb_cnt, vc_cnt;   /* pole-voltage references, PWM compare counts 0 .. pwm_period_cnt
                                        * (duty = cnt / pwm_period_cnt) of the period ending at this sample */
    uint16_t vdc_cnt;                  /* DC-link voltage, ADC counts 0 .. 2^vdc_adc_bits - 1 */
    uint16_t has_v;                    /* 1: va/vb/vc/vdc_cnt are valid; 0: no voltages (as today) */
    int16_t winding_c16;               /* stator winding temperature, 1/16 degC per LSB; INT16_MIN: none */
} obs_sample_t;

/* Status word bits (obs_output_t.status). */
#define OBS_ST_INPUT_SAT      (1u << 0)  /* an ADC sample at a rail, or Clarke/Park saturated */
#define OBS_ST_CALIB_INVALID  (1u << 1)  /* bad version or CRC: nothing is estimated, outputs 0 */
#define OBS_ST_STANDSTILL     (1u << 2)  /* vehicle held at rest (vx == 0 by the standstill rule) */
#define OBS_ST_ANGLE_JUMP     (1u << 3)  /* angle innovation beyond the speed envelope */
/* Bit 4 is free: it was I0_NONZERO, |i0| beyond its threshold, which the diagnosis' current sum
 * (OBS_ST_FAULT_ISUM) tests on the same sum (docs/signals.md). */
#define OBS_ST_SPEED_LIMIT    (1u << 5)  /* speed estimate clamped to +-max_speed */
/* Bit 11: the flux estimator's (firmware/est_flux.c): the magnet's flux is estimated from the
 * voltages and the torque uses it; clear, the flux is the params' flux_wb. */
#define OBS_ST_FLUX_EST       0x00000800u
/* Bits 13-15: the estimators' (firmware/estimator.h, [estimator] enable = 1). */
#define OBS_ST_EST_CONVERGED  0x00002000u /* the mass has had enough informative updates */
#define OBS_ST_BRAKING        0x00004000u /* friction braking (switch, or inferred without it) */
#define OBS_ST_WHEEL_SLIP     0x00008000u /* implausible wheel acceleration (spin or lock): vx
                                            coasts on the model */
/* Bit 12 and bit 29: the estimators' watch on themselves and on the brake-light switch
 * (firmware/est_watch.c, firmware/est_switch.c; docs/estimator.md "Self-watch"). */
#define OBS_ST_EST_RESET      0x00001000u /* the self-watch reset mass or grade: the grade (and,
                                            until EST_CONVERGED again, the mass) not valid */
#define OBS_ST_FAULT_BRAKE_SWITCH 0x20000000u /* the brake-light switch stuck or chattering:
                                            the estimators run as if it were unknown */
#define OBS_ST_VX_LIMIT       (1u << 6)  /* vx held at the edge of its full scale (the integral of
                                            ax left the envelope); ax is still reported */

/* Every estimate, each in its documented format (docs/signals.md): currents Q15 of the
 * current full scale, the rest Q31 of their full scale in obs_calib_t. */
typedef struct {
    q15_t id_q15, iq_q15;
    q31_t tm_q31;      /* Tm, motor torque (6) */
    q31_t wm_q31;      /* wm, rotor speed from the angle-tracking observer */
    q31_t ww_q31;      /* ww = wm / G, wheel speed */
    q31_t dwm_q31;     /* dwm/dt (18) */
    q31_t tw_q31;      /* Tw (12) */
    q31_t tas_q31;     /* Tas (19) */
    q31_t fx_q31;      /* Fx (20) */
    q31_t fzf_q31;     /* Fzf (21) */
    q31_t fzr_q31;     /* Fzr (22) */
    q31_t ax_q31;      /* ax (24) with the standstill rule */
    q31_t vx_q31;      /* vx = integral of ax */
    uint32_t status;   /* OBS_ST_* */
    /* The estimators' (firmware/estimator.h), published by the background task and written
     * into each sample's output by the PWM task (firmware/task/pwm_task.c); observer_step leaves them
     * (refusing the calibration, it zeroes them with the rest). */
    q31_t mass_q31;    /* vehicle mass estimate */
    q31_t grade_q31;   /* road grade estimate (rad, uphill > 0) */
    q31_t fbrake_q31;  /* friction-brake force estimate (>= 0) */
    q31_t flux_q31;    /* magnet flux linkage the torque uses (the params' until OBS_ST_FLUX_EST) */
    q31_t magnet_q31;  /* magnet temperature from it (flux_ref_temp_c until OBS_ST_FLUX_EST) */
} obs_output_t;

/* *d = *s as two runs of words: gcc copies a struct of at most 64 bytes inline (LDM/STM), a
 * larger one by a memcpy call, which is a byte loop on the boards (board/common/libc_min.c);
 * the interrupt copies outputs on its publishing samples (snapshot, CAN, XCP, the QEMU ring). */
#define OBS_OUTPUT_SPLIT 32u   /* bytes before fzf_q31 (firmware/observer.c checks it) */
static inline void obs_output_copy(obs_output_t *d, const obs_output_t *s)
{
    __builtin_memcpy(d, s, OBS_OUTPUT_SPLIT);
    __builtin_memcpy(&d->fzf_q31, &s->fzf_q31, sizeof *s - OBS_OUTPUT_SPLIT);
}

/* The caller-owned state (its fields are private to observer.c). */
typedef struct {
    int64_t xi;                 /* PLL speed integrator, turn32 per sample * 2^32 */
    int64_t vx;                 /* vx accumulator: its high word is vx_q31 */
    uint32_t theta_hat;         /* PLL predicted mechanical angle, turn32 */
    uint32_t jumps;             /* consecutive ANGLE_JUMP samples (beside theta_hat, 8-byte
                                   aligned: the common path stores both in one STRD) */
    uint32_t e_lim;             /* jump threshold in use: e_jump when locked, 0 while seeding */
    uint32_t seed;              /* OBS_SEED_*: where the two-sample start of the PLL is */
    /* Tm's two factors, read as one LDRD: calib tm_k_iq and tm_k_idiq at init; the PWM task
     * rewrites tm_k[0] at a block's start (observer_set_torque_k: the flux estimate's and the
     * flux map's factor of iq, firmware/fluxmap.h) */
    q31_t tm_k[2];
    const obs_calib_t *calib;   /* the calibration observer_init accepted (else a dummy) */
} obs_state_t;

/* init: take the accepted calibration (calib_accept's, calib.h: init checks nothing itself) or
 * NULL, and reset. NULL (a refused calibration) makes every later step output zeros with
 * OBS_ST_CALIB_INVALID, as does a step called with any other calibration pointer than the one
 * init was given.
 * reset: forget every estimate (PLL re-locks on the next angle, vx = 0); keeps the calibration.
 * step: one sample in, every estimate out; `out` is fully written on every call, but for the
 * estimators' fields, which the PWM task writes (a refused calibration zeroes those too). */

void observer_init(obs_state_t *s, const obs_calib_t *c);
void observer_reset(obs_state_t *s);
/* Go on with another accepted calibration c (calib_accept), keeping every estimate. */
void observer_set_calib(obs_state_t *s, const obs_calib_t *c);
void observer_step(obs_state_t *s, const obs_calib_t *c, const obs_sample_t *in, obs_output_t *out);

/* The torque's factor of iq (calib.h tm_k_iq's format, > Q31_MIN; fluxmap_tm_k_iq's) from the
 * next step on; init and set_calib make it the calibration's tm_k_iq again (reset keeps it).
 * Inline: the PWM task calls it at every block's start, on its longest path (a call there
 * costs 2 instructions more, make bench-target). */
static inline void observer_set_torque_k(obs_state_t *s, q31_t k_iq)
{
    s->tm_k[0] = k_iq;
}

#endif
