/* The double-precision reference of the whole observer (docs/observer.md): the same quantised
 * inputs and the same rules as the fixed-point core, but every quantity a double in SI units.
 * It is written from the documents, not from firmware/, so that it is an independent oracle
 * for the golden tests and for `replay --compare`.
 *
 * Usage: ref_init() once per params set, ref_step() per PWM sample, ref_reset() to restart.
 * ref_closed_forms() is the pure part (eqs. 6, 12, 18-24) for tools that have id, iq and wm
 * already (plant simulation, sweeps). */
#ifndef REFERENCE_H
#define REFERENCE_H

#include <stdint.h>
#include "params.h"
#include "estimates.h"
#include "observer.h"   /* obs_sample_t, OBS_ST_* */

/* Constants fixed by the params (docs/observer.md, step 3 and 4), SI units. */
typedef struct {
    double ts_s;            /* sampling period 1 / pwm_hz */
    double kt;              /* 3P/4, Tm = kt * Psi (6) */
    double kair_kg_m;       /* 1/2 CD rho A */
    double jstar_kgm2;      /* J*total = Jtotal - Jw/G */
    double dm_kg;           /* delta-m = Jtotal G m / (m Rw^2 - Jw) */
    double m_eff_kg;        /* M = m + delta-m */
    double c_res_n;         /* C = m g (sin phi + mu_x), grade + rolling force of (24) */
    double r1_mps2;         /* mu_x m g / M: the rolling term of (24) */
    double r0_mps2;         /* mu_x m g cos(phi) / M: static threshold at rest */
    double i_fs_a;          /* current full scale; currents are limited to [-i_fs, i_max] */
    double i_max_a;         /* i_fs * 32767/32768, the largest Q15 value: id, iq */
    double i_max17_a;       /* i_fs * (1 - 2^-17), the largest Q17 value: i_alpha, i_beta */
    double adc_mid_cnt;     /* 2^(adc_bits-1): the count of 0 A */
    uint32_t adc_max_cnt;   /* 2^adc_bits - 1: the upper rail */
    uint32_t angle_cnt;     /* counts per mechanical turn, 2^angle_bits */
    uint32_t pole_pairs;    /* P/2 */
    double kp_1ps, ki_1ps2; /* PLL gains 2 zeta wn, wn^2 */
    double wmax_radps;      /* speed envelope */
    double e_jump_rad;      /* innovation beyond this is a jump: wmax Ts + 4 angle LSB */
    double standstill_radps;
} ref_derived_t;

typedef struct {
    params_t p;
    ref_derived_t d;
    /* angle-tracking observer (docs/observer.md step 2) */
    int seed;                 /* 2: the next sample is the first of a start, 1: the second, 0: tracking */
    double theta_hat_rad;     /* predicted mechanical angle of this sample, in [0, 2 pi) */
    double xi_radps;          /* integrator state */
    double w_hat_radps;       /* PLL speed, before the standstill gate */
    double e_rad;             /* innovation as used (0 on a jump sample) */
    unsigned jumps;           /* consecutive jump samples */
    /* vehicle speed (step 4) */
    double vx_mps;
} ref_t;

void ref_derive(const params_t *p, ref_derived_t *d);

/* 0, or -1 if the params do not pass params_validate. */
int ref_init(ref_t *r, const params_t *p);
void ref_reset(ref_t *r);
void ref_step(ref_t *r, const obs_sample_t *in, est_t *out);

/* The closed forms for given id, iq (A) and wm (rad/s): id, iq, tm, wm, ww, dwm, tw, tas, fx,
 * fzf, fzr, and ax = a_cf of (24) (the paper's form, no standstill rule); vx = 0, flags = 0. */
void ref_closed_forms(const params_t *p, double id_A, double iq_A, double wm_radps, est_t *out);

/* The standstill rule (step 4): from a_cf of (24) and the speed before the sample, the applied
 * acceleration (*ax_mps2) and the speed at the end of the sample (returned). */
double ref_vx_step(const ref_derived_t *d, double a_cf_mps2, double vx_mps, double *ax_mps2);

#endif
