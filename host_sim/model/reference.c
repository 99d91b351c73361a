/* The double-precision reference observer. Each step cites docs/observer.md ("step N") and the
 * equation numbers of EQUATIONS.md ("(N)"). Kept deliberately literal: it is the oracle. */
#include "reference.h"

#include <math.h>
#include <string.h>

#define TWO_PI 6.283185307179586

void ref_derive(const params_t *p, ref_derived_t *d)
{
    double m = p->vehicle_mass_kg, g = p->vehicle_gravity_m_s2, rw = p->vehicle_wheel_radius_m;
    double gr = p->vehicle_gear_ratio, jt = p->vehicle_inertia_total_kgm2;
    double jw = p->vehicle_wheel_inertia_kgm2, phi = p->vehicle_road_angle_rad;
    double mu = p->vehicle_rolling_resistance;

    memset(d, 0, sizeof *d);
    d->ts_s = 1.0 / p->sensing_pwm_hz;
    d->kt = 3.0 * p->motor_poles / 4.0;
    d->kair_kg_m = 0.5 * p->vehicle_drag_coefficient * p->vehicle_air_density_kg_m3 *
                   p->vehicle_frontal_area_m2;
    d->jstar_kgm2 = jt - jw / gr;
    d->dm_kg = jt * gr * m / (m * rw * rw - jw);
    d->m_eff_kg = m + d->dm_kg;
    d->c_res_n = m * g * (sin(phi) + mu);
    d->r1_mps2 = mu * m * g / d->m_eff_kg;
    d->r0_mps2 = mu * m * g * cos(phi) / d->m_eff_kg;

    d->i_fs_a = p->sensing_current_full_scale_a;
    d->i_max_a = d->i_fs_a * 32767.0 / 32768.0;
    d->i_max17_a = d->i_fs_a * 131071.0 / 131072.0;
    d->adc_mid_cnt = ldexp(1.0, (int)p->sensing_adc_bits - 1);
    d->adc_max_cnt = (1u << (unsigned)p->sensing_adc_bits) - 1u;
    d->angle_cnt = 1u << (unsigned)p->sensing_angle_bits;
    d->pole_pairs = (uint32_t)(p->motor_poles / 2.0);

    /* step 2: wn = 2 pi fn, Kp = 2 zeta wn, Ki = wn^2 */
    {
        double wn = TWO_PI * p->observer_speed_bandwidth_hz;
        d->kp_1ps = 2.0 * p->observer_speed_damping * wn;
        d->ki_1ps2 = wn * wn;
    }
    d->wmax_radps = p->sensing_max_speed_radps;
    d->e_jump_rad = d->wmax_radps * d->ts_s + 4.0 * TWO_PI / (double)d->angle_cnt;
    d->standstill_radps = p->observer_standstill_speed_radps;
}

/* Closed forms (step 3) with the derived constants already at hand. W = wm |wm| stands for
 * wm^2 so that the air term opposes motion in reverse too. */
static void closed_forms(const params_t *p, const ref_derived_t *d, double id, double iq,
                         double wm, est_t *o)
{
    double g = p->vehicle_gravity_m_s2, m = p->vehicle_mass_kg, rw = p->vehicle_wheel_radius_m;
    double gr = p->vehicle_gear_ratio, eta = p->vehicle_efficiency;
    double jt = p->vehicle_inertia_total_kgm2, jas = p->vehicle_axle_inertia_kgm2;
    double phi = p->vehicle_road_angle_rad, mu = p->vehicle_rolling_resistance;
    double a1 = p->vehicle_cg_to_front_axle_m, a2 = p->vehicle_cg_to_rear_axle_m;
    double h = p->vehicle_cg_height_m;
    double M = d->m_eff_kg, js = d->jstar_kgm2, kair = d->kair_kg_m;
    double P = p->motor_poles;
    double psi = p->motor_flux_wb * iq + (p->motor_ld_h - p->motor_lq_h) * id * iq;
    double w2 = wm * fabs(wm);
    double air_n = kair * (rw / gr) * (rw / gr) * w2;   /* kair vx^2 with vx = wm Rw / G */
    double c_tas, c_fx;

    memset(o, 0, sizeof *o);
    o->id = id;
    o->iq = iq;
    o->wm = wm;
    o->ww = wm / gr;                                                     /* ww = wm / G */
    o->tm = d->kt * psi;                                                 /* (6) */
    o->dwm = gr / (rw * M) * ((gr * eta / rw) * o->tm - d->c_res_n - air_n);  /* (18) */
    o->tw = gr * eta * o->tm - js * o->dwm;                              /* (12) */

    /* (19) and (20) as the paper writes them, k1 Psi + k2 wm^2 + k0 */
    c_tas = m * g * (js * gr - jas) * (sin(phi) + mu) / (rw * M);
    o->tas = (3.0 * P * gr * eta / 4.0) * (1.0 + (jas - js * gr) / (rw * rw * M)) * psi +
             kair * rw * (js * gr - jas) / (gr * gr * M) * w2 + c_tas;
    c_fx = m * g * jt * gr * (sin(phi) + mu) / (rw * rw * M);
    o->fx = (3.0 * P * gr * eta / (4.0 * rw)) * (1.0 - jt * gr / (rw * rw * M)) * psi +
            jt * kair / (gr * M) * w2 + c_fx;

    o->fzf = (a2 * m * g * cos(phi) - h * o->fx) / (a1 + a2);           /* (21) */
    o->fzr = (a1 * m * g * cos(phi) + h * o->fx) / (a1 + a2);           /* (22) */
    o->ax = ((3.0 * P * gr * eta / (4.0 * rw)) * psi - (kair * rw * rw / (gr * gr)) * w2 -
             d->c_res_n) / M;                                            /* (24) */
    /* The estimators' outputs with [estimator] enable = 0 (firmware/estimator.h): the params'
     * mass and road angle, no brake force. */
    o->mass = m;
    o->grade = phi;
    o->fbrake = 0.0;
    o->flux = p->motor_flux_wb;   /* the flux estimator's outputs before an estimate */
    o->magnet = p->motor_flux_ref_temp_c;
}

void ref_closed_forms(const params_t *p, double id_A, double iq_A, double wm_radps, est_t *out)
{
    ref_derived_t d;
    ref_derive(p, &d);
    closed_forms(p, &d, id_A, iq_A, wm_radps, out);
}

double ref_vx_step(const ref_derived_t *d, double a_cf_mps2, double vx_mps, double *ax_mps2)
{
    double a, v;
    if (vx_mps > 0.0) {
        a = a_cf_mps2;
    } else if (vx_mps < 0.0) {
        a = a_cf_mps2 + 2.0 * d->r1_mps2;   /* rolling resistance now opposes backward motion */
    } else {
        /* At rest: static friction holds the car until drive - grade - air exceeds it. */
        double a_free = a_cf_mps2 + d->r1_mps2;
        if (a_free > d->r0_mps2) {
            a = a_free - d->r0_mps2;
        } else if (a_free < -d->r0_mps2) {
            a = a_free + d->r0_mps2;
        } else {
            a = 0.0;
        }
    }
    v = vx_mps + a * d->ts_s;
    if ((vx_mps > 0.0 && v < 0.0) || (vx_mps < 0.0 && v > 0.0)) {
        v = 0.0;   /* the car stops; it does not reverse through zero in one step */
    }
    *ax_mps2 = a;
    return v;
}

int ref_init(ref_t *r, const params_t *p)
{
    char err[200];
    if (params_validate(p, err, sizeof err) != 0) {
        return -1;
    }
    memset(r, 0, sizeof *r);
    r->p = *p;
    ref_derive(p, &r->d);
    ref_reset(r);
    return 0;
}

void ref_reset(ref_t *r)
{
    r->seed = 2;
    r->theta_hat_rad = 0.0;
    r->xi_radps = 0.0;
    r->w_hat_radps = 0.0;
    r->e_rad = 0.0;
    r->jumps = 0;
    r->vx_mps = 0.0;
}

/* x limited to [lo, hi]; a limited value sets `bit` in *flags. */
static double limit(double x, double lo, double hi, uint32_t bit, uint32_t *flags)
{
    if (x < lo) {
        *flags |= bit;
        return lo;
    }
    if (x > hi) {
        *flags |= bit;
        return hi;
    }
    return x;
}

/* An ADC count in amperes (docs/observer.md "Inputs"). A count at a rail sets INPUT_SAT; so
 * does one above the top rail, outside the converter's range, which is read as it is (the
 * limits of step 1 hold its current). */
static double adc_to_a(const ref_derived_t *d, uint16_t cnt, uint32_t *flags)
{
    uint32_t c = cnt;
    if (c >= d->adc_max_cnt || c == 0u) {
        *flags |= OBS_ST_INPUT_SAT;
    }
    return ((double)c - d->adc_mid_cnt) * d->i_fs_a / d->adc_mid_cnt;
}

/* e wrapped to [-pi, pi) */
static double wrap_pm_pi(double e)
{
    return e - TWO_PI * floor((e + 0.5 * TWO_PI) / TWO_PI);
}

/* Step 2: the type-2 angle-tracking PLL. Returns the PLL speed w_hat (ungated). */
static double speed_observer(ref_t *r, double theta_m, uint32_t *flags)
{
    const ref_derived_t *d = &r->d;
    double lsb = TWO_PI / (double)d->angle_cnt;
    r->e_rad = 0.0;
    if (r->seed == 0) {
        double e = wrap_pm_pi(theta_m - r->theta_hat_rad);
        if (fabs(e) > d->e_jump_rad) {
            /* A glitch: coast (e = 0). Eight in a row is a real re-reference: this sample is
             * the first of a start (below), xi kept. */
            *flags |= OBS_ST_ANGLE_JUMP;
            e = 0.0;
            r->jumps++;
            if (r->jumps >= 8u) {
                r->jumps = 0;
                r->seed = 2;
            }
        } else {
            r->jumps = 0;
        }
        if (r->seed == 0) {
            r->e_rad = e;
            r->xi_radps = limit(r->xi_radps + d->ki_1ps2 * d->ts_s * e, -d->wmax_radps,
                                d->wmax_radps, OBS_ST_SPEED_LIMIT, flags);
            r->w_hat_radps = limit(r->xi_radps + d->kp_1ps * e, -d->wmax_radps, d->wmax_radps,
                                   OBS_ST_SPEED_LIMIT, flags);
            /* prediction for the next sample, kept in one turn */
            r->theta_hat_rad += r->w_hat_radps * d->ts_s;
            r->theta_hat_rad -= TWO_PI * floor(r->theta_hat_rad / TWO_PI);
            return r->w_hat_radps;
        }
    }
    if (r->seed == 2) {
        /* The first sample of a start (after a reset, or re-locking): theta_hat for the next
         * sample is theta_m, no prediction; the speed is xi as it stands (0 after a reset). */
        r->seed = 1;
        r->theta_hat_rad = theta_m;
        r->w_hat_radps = r->xi_radps;
    } else {
        /* The second: the speed is the step from the first, limited; a step of one count or
         * none is sensor jitter, speed 0. Then tracking, predicting from theta_m. */
        double step = wrap_pm_pi(theta_m - r->theta_hat_rad);
        if (fabs(step) < 1.5 * lsb) {
            step = 0.0;
        }
        r->seed = 0;
        r->xi_radps = limit(step / d->ts_s, -d->wmax_radps, d->wmax_radps, OBS_ST_SPEED_LIMIT, flags);
        r->w_hat_radps = r->xi_radps;
        r->theta_hat_rad = theta_m + r->w_hat_radps * d->ts_s;
        r->theta_hat_rad -= TWO_PI * floor(r->theta_hat_rad / TWO_PI);
    }
    return r->w_hat_radps;
}

void ref_step(ref_t *r, const obs_sample_t *in, est_t *out)
{
    const ref_derived_t *d = &r->d;
    uint32_t flags = 0;
    double ia, ib, i_alpha, i_beta, theta_m, theta_e, c, s, id, iq, w_hat, wm, vx, a_int;
    uint32_t th = (uint32_t)in->theta_cnt % d->angle_cnt;   /* bits above the sensor's ignored */

    /* Step 1: Clarke (1), amplitude-invariant. */
    ia = adc_to_a(d, in->ia_cnt, &flags);
    ib = adc_to_a(d, in->ib_cnt, &flags);
    if (in->three_phase) {
        double ic = adc_to_a(d, in->ic_cnt, &flags);
        i_alpha = (2.0 * ia - ib - ic) / 3.0;   /* i0 drops out (the diagnosis checks it) */
        i_beta = (ib - ic) / sqrt(3.0);
    } else {
        i_alpha = ia;
        i_beta = (ia + 2.0 * ib) / sqrt(3.0);
    }
    i_alpha = limit(i_alpha, -d->i_fs_a, d->i_max17_a, OBS_ST_INPUT_SAT, &flags);
    i_beta = limit(i_beta, -d->i_fs_a, d->i_max17_a, OBS_ST_INPUT_SAT, &flags);

    /* theta_m = 2 pi (cnt + 1/2) / 2^bits, the centre of the count's cell; theta_e = (P/2)
     * theta_m wrapped to one turn, done on the half counts so that it is exact. */
    theta_m = TWO_PI * ((double)th + 0.5) / (double)d->angle_cnt;
    theta_e = TWO_PI * (double)((d->pole_pairs * (2u * th + 1u)) % (2u * d->angle_cnt)) /
              (2.0 * (double)d->angle_cnt);
    c = cos(theta_e);
    s = sin(theta_e);
    id = limit(i_alpha * c + i_beta * s, -d->i_fs_a, d->i_max_a, OBS_ST_INPUT_SAT, &flags);
    iq = limit(-i_alpha * s + i_beta * c, -d->i_fs_a, d->i_max_a, OBS_ST_INPUT_SAT, &flags);

    /* Step 2: speed; the gate hides angle-LSB jitter at rest from the outputs only. */
    w_hat = speed_observer(r, theta_m, &flags);
    wm = fabs(w_hat) < d->standstill_radps ? 0.0 : w_hat;

    /* Step 3: closed forms (6), (12), (18)-(24). */
    closed_forms(&r->p, d, id, iq, wm, out);

    /* Step 4: acceleration and speed with the standstill rule. */
    /* The ax output stays the closed form (24), like every other output (docs/observer.md);
     * the standstill rule shapes only what is integrated. */
    vx = ref_vx_step(d, out->ax, r->vx_mps, &a_int);
    r->vx_mps = vx;
    out->vx = vx;
    if (vx == 0.0) {
        flags |= OBS_ST_STANDSTILL;
    }
    out->flags = flags;
}
