/* The calibration compiler's core (calibgen.h): every coefficient of docs/observer.md in
 * double, then the full scales, then the fixed-point constants, each checked against the
 * integer range it lives in. Field formats: firmware/calib.h and docs/signals.md.
 *
 * Full scales: the bound of each signal over the envelope |phase current| <= I_fs (so |id|,
 * |iq| <= I_fs), |wm| <= max_speed, rounded up to two significant digits and strictly above the
 * bound (Q31 cannot hold 1.0); FS(ww) is FS(wm) / G and FS(dwm) is (G / Rw) FS(ax) exactly (so
 * that ww_q31 = wm_q31 and dwm_q31 = acf_q31). After quantising, the worst case of every 64-bit accumulator is
 * checked in integers; should rounding of the constants push one over, that full scale moves
 * to the next readable value. */
#include "calibgen.h"
#include "can_dbc.h"

#include <math.h>
#include <stdarg.h>
#include <string.h>

#include "bg_task.h"
#include "crc32.h"
#include "estimator.h"
#include "fmapgen.h"

#define TWO_PI 6.283185307179586
#define TWO_32 4294967296.0
#define TWO_31 2147483648.0
#define Q15_FS 32768.0

/* Relative size of the smallest step a gain may be rounded to: a gain below 2^10 LSB would be
 * off by more than 0.05 % (Ki*Ts^2, the vx step). */
#define MIN_GAIN_LSB 1024.0

/* A closed form in SI: y = k1 Tm + k2 W + k0 (W = wm |wm|). */
typedef struct {
    double k1, k2, k0;
} lin_si_t;

static int fail(char *err, size_t errlen, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
    return -1;
}

/* The smallest two-significant-digit value strictly above x (x > 0): 1146 -> 1200,
 * 1000 -> 1100, 49.1 -> 50. */
/* FS(Tm), and every full scale bounded through it, cover a magnet of up to FLUX_ROOM times
 * flux_wb: the torque follows the flux estimate (a magnet 83 K colder than flux_ref_temp_c at
 * -0.12 %/K, or strong at delivery). Without it the rounding alone was the room: 12.7 % on the
 * paper's 8-pole motor, 0.16 % on a 6-pole one. */
#define FLUX_ROOM 1.1

static double readable_above(double x)
{
    double unit = pow(10.0, floor(log10(x)) - 1.0);
    double m = ceil(x / unit * (1.0 - 1e-12));
    while (m * unit <= x * (1.0 + 1e-9)) {
        m += 1.0;
    }
    return m * unit;
}

/* Bound of |y| over |Tm| <= tm_max, |W| <= w_max. */
static double lin_bound(const lin_si_t *l, double tm_max, double w_max)
{
    return fabs(l->k1) * tm_max + fabs(l->k2) * w_max + fabs(l->k0);
}

/* A factor x * 2^bits as an int32, or -1 when |x * 2^bits| does not fit. */
static int to_fixed(double x, int bits, int32_t *q)
{
    double v = ldexp(x, bits);
    if (!(fabs(v) < TWO_31 - 1.0)) {
        return -1;
    }
    *q = (int32_t)llround(v);
    return 0;
}

/* A range [lo, hi] of a Q31 signal, in LSB, and whether it is strictly inside Q31 with a
 * margin of a few LSB for the truncations. */
typedef struct {
    double lo, hi;
} range_t;

static int in_q31(range_t r)
{
    return r.lo > -TWO_31 + 8.0 && r.hi < TWO_31 - 8.0;
}

/* A constant factor of the estimators (calib.h est_k_t): k = scale 2^sh with the largest sh
 * that keeps |k| < 2^30 (|scale| < 2^30), 0 for 0. */
static est_k_t est_k(double scale)
{
    est_k_t f = { 0, 0u };
    int sh = 0;
    if (scale != 0.0 && fabs(scale) < 1073741824.0) {
        while (sh < 62 && fabs(ldexp(scale, sh + 1)) < 1073741824.0) {
            sh++;
        }
        f.k = (int32_t)llround(ldexp(scale, sh));
        f.sh = (uint32_t)sh;
    }
    return f;
}

/* The steady-state Kalman gain of x = [v, d], v' = v + Tb (a + d), d' = d, y = v, with the
 * process noise (sa Tb)^2 on v and (sd Tb)^2 on d and the measurement noise sv^2: the Riccati
 * recursion iterated to its fixed point. */
static void kalman_gain(double tb, double sv, double sa, double sd, double *k1, double *k2)
{
    double p11 = 1.0, p12 = 0.0, p22 = 1.0;
    int i;
    for (i = 0; i < 200000; i++) {
        /* predict: P = F P F' + Q, F = [1 Tb; 0 1] */
        double a11 = p11 + 2.0 * tb * p12 + tb * tb * p22 + sa * sa * tb * tb;
        double a12 = p12 + tb * p22, a22 = p22 + sd * sd * tb * tb;
        double s = a11 + sv * sv, g1 = a11 / s, g2 = a12 / s;
        double n11 = (1.0 - g1) * a11, n12 = (1.0 - g1) * a12, n22 = a22 - g2 * a12;
        int done = fabs(g1 - *k1) < 1e-15 && fabs(g2 - *k2) < 1e-13;
        *k1 = g1;
        *k2 = g2;
        p11 = n11;
        p12 = n12;
        p22 = n22;
        if (done && i > 10) {
            break;
        }
    }
}

/* A stop counts as friction read with the brake switch released once its signature (the
 * regeneration at its limit and an unexplained deceleration, est_switch.c) has stood this long:
 * a block or two of it may be the filter's noise at the limit. */
#define SWITCH_SIGNATURE_S 0.25

/* The estimators' constants (calib.h obs_est_calib_t) and the full scales of mass, grade and
 * brake force. */
static int est_build(const params_t *p, double dm, obs_calib_t *cal, obs_scales_t *fs, char *err,
                     size_t errlen)
{
    obs_est_calib_t *c = &cal->est;
    const double m0 = p->vehicle_mass_kg, g = p->vehicle_gravity_m_s2, rw = p->vehicle_wheel_radius_m;
    const double gr = p->vehicle_gear_ratio, eta = p->vehicle_efficiency;
    const double n = (double)BG_TASK_DECIM, tb = n / p->sensing_pwm_hz;
    const double kair = 0.5 * p->vehicle_drag_coefficient * p->vehicle_air_density_kg_m3 *
                        p->vehicle_frontal_area_m2;
    const double l = p->vehicle_cg_to_front_axle_m + p->vehicle_cg_to_rear_axle_m;
    const double m_lo = p->estimator_mass_min_ratio * m0, m_hi = p->estimator_mass_max_ratio * m0;
    double k1 = 0.0, k2 = 0.0, decim, window, tw, mm_lo;
    unsigned sh;

    decim = floor(1.0 / (p->estimator_rls_rate_hz * tb) + 0.5);
    if (decim < 1.0) {
        return fail(err, errlen, "estimator.rls_rate_hz: above the block rate %g Hz", 1.0 / tb);
    }
    window = floor(p->estimator_rls_window_s / (decim * tb) + 0.5);
    if (window < 1.0 || window > (double)EST_WINDOW_MAX) {
        return fail(err, errlen, "estimator.rls_window_s: %g RLS periods, must be 1 .. %u",
                    window, EST_WINDOW_MAX);
    }
    if (!(p->estimator_mass_cov_min <= p->estimator_mass_cov_init &&
          p->estimator_mass_cov_init <= p->estimator_mass_cov_max)) {
        return fail(err, errlen, "estimator.mass_cov_init: must be within [mass_cov_min, mass_cov_max]");
    }
    if (!(p->estimator_grade_cov_min <= p->estimator_grade_cov_init &&
          p->estimator_grade_cov_init <= p->estimator_grade_cov_max)) {
        return fail(err, errlen, "estimator.grade_cov_init: must be within [grade_cov_min, grade_cov_max]");
    }
    if (p->estimator_brake_blending != 0.0 && p->brake_regen_decel_mps2 == 0.0 &&
        p->brake_regen_power_w == 0.0) {
        return fail(err, errlen, "estimator.brake_blending: needs a regeneration limit "
                    "(brake.regen_decel_mps2 or brake.regen_power_w > 0)");
    }
    if (floor(p->estimator_batch_s / (decim * tb) + 0.5) > 200.0) {
        return fail(err, errlen, "estimator.batch_s: %g RLS periods, must be at most 200",
                    floor(p->estimator_batch_s / (decim * tb) + 0.5));
    }
    {   /* the batch's reference and at least two sub-periods after it (est_batch.c est_batch_step) */
        double bn = floor(p->estimator_batch_s / (decim * tb) + 0.5);
        if (bn != 0.0 && bn < (double)(EST_BATCH_REF + 3u)) {
            return fail(err, errlen, "estimator.batch_s: %g RLS periods, must be 0 (off) or at "
                        "least %u", bn, EST_BATCH_REF + 3u);
        }
    }
    tw = window * decim * tb;
    kalman_gain(tb, p->estimator_vx_meas_noise_mps, p->estimator_vx_accel_noise_mps2,
                p->estimator_vx_disturbance_rate_mps3, &k1, &k2);
    if (!(k1 < 0.5) || !(k2 * 16777216.0 < TWO_31 - 1.0) || ldexp(k1, 32) < MIN_GAIN_LSB) {
        return fail(err, errlen, "estimator.vx_meas_noise_mps: the Kalman gains (%g, %g /s) are "
                    "out of range (K1 in [2^-22, 0.5), K2 < 128 /s)", k1, k2);
    }

    c->enable = (uint32_t)p->estimator_enable;
    c->decim = BG_TASK_DECIM;
    c->fd_tm = est_k(gr * eta / rw * ldexp(1.0, (int)EST_TM_SHIFT) / n * fs->tm / TWO_31 * 256.0);
    c->fd_wm = est_k(gr * eta / rw * p->motor_viscous_friction_nms * fs->wm / TWO_31 * 256.0);
    c->fd_regen = est_k(1.0 / (eta * eta));
    c->dm_mot = (int32_t)llround((1.0 - eta) * dm * 256.0);
    c->dm_regen = (int32_t)llround((1.0 - 1.0 / eta) * dm * 256.0);
    c->v_wm = est_k(rw / gr * fs->wm / TWO_31 * 65536.0);
    c->air = est_k(kair / 256.0);
    c->kv_tb = (int32_t)llround(tb * 16777216.0);
    c->k1_q32 = (int32_t)llround(ldexp(k1, 32));
    c->k2_q24 = (int32_t)llround(k2 * 16777216.0);
    c->gmu = (int32_t)llround(g * p->vehicle_rolling_resistance * 16777216.0);
    c->x1_init = (int32_t)llround(m0 / (m0 + dm) * 268435456.0);
    c->x2_init = (int32_t)llround(m0 / (m0 + dm) * g *
                                  (p->vehicle_rolling_resistance + sin(p->vehicle_road_angle_rad)) *
                                  16777216.0);
    c->x2_max = (int32_t)llround(g * (p->vehicle_rolling_resistance + sin(0.5)) * 16777216.0);
    c->gs_init = (int32_t)llround(g * sin(p->vehicle_road_angle_rad) * 16777216.0);
    c->gs_max = (int32_t)llround(g * sin(0.5) * 16777216.0);
    c->m0 = (int32_t)llround(m0 * 256.0);
    c->dm = (int32_t)llround(dm * 256.0);
    c->x1_min = (int32_t)llround(m0 / (m_hi + dm) * 268435456.0);
    c->x1_max = (int32_t)llround(m0 / (m_lo + dm) * 268435456.0);
    mm_lo = (m_lo + dm) * 256.0;   /* 2^(24 + sh) / mm < 2^30 */
    for (sh = 0; sh < 38u && ldexp(1.0, 24 + (int)sh + 1) / mm_lo < 1073741824.0; sh++) {
    }
    c->inv_m_sh = sh;
    c->v_gate = (int32_t)llround(p->estimator_slip_gate_mps * 65536.0);
    c->v_move = (int32_t)llround(p->estimator_rls_min_speed_mps * 65536.0);
    c->v_stop = (int32_t)llround(p->estimator_stop_speed_mps * 65536.0);
    c->coast_max = (uint32_t)llround(p->estimator_coast_max_s / tb);
    c->rls_decim = (uint32_t)decim;
    c->rls_window = (uint32_t)window;
    c->hold_blocks = (uint32_t)llround(p->estimator_brake_hold_s / tb);
    c->lam1 = (int32_t)llround(p->estimator_rls_mass_forgetting * 1073741824.0);
    c->lam2 = (int32_t)llround(p->estimator_rls_grade_forgetting * 1073741824.0);
    c->p1_min = (int32_t)llround(p->estimator_mass_cov_min * 1073741824.0);
    c->p1_max = (int32_t)llround(p->estimator_mass_cov_max * 1073741824.0);
    c->p1_init = (int32_t)llround(p->estimator_mass_cov_init * 1073741824.0);
    c->p2_min = (int32_t)llround(p->estimator_grade_cov_min * 1073741824.0);
    c->p2_max = (int32_t)llround(p->estimator_grade_cov_max * 1073741824.0);
    c->p2_init = (int32_t)llround(p->estimator_grade_cov_init * 1073741824.0);
    c->exc_lp = (int32_t)llround((1.0 - exp(-decim * tb / p->estimator_rls_mean_s)) * 1073741824.0);
    c->exc_min = (int32_t)llround(p->estimator_rls_excitation_mps2 * 16777216.0);
    c->trend_k = est_k(p->estimator_grade_carry_m > 0.0
                           ? p->estimator_rls_mean_s / p->estimator_grade_carry_m : 0.0);
    c->batch_n = (uint32_t)floor(p->estimator_batch_s / (decim * tb) + 0.5);
    {   /* the speed noise of a sub-period's mean in Q10 m/s, over the prior's sd of x1 */
        double sv = p->estimator_vx_meas_noise_mps / sqrt(decim) * 1024.0;
        c->batch_lam = (int32_t)llround(fmin(sv * sv / (p->estimator_batch_mass_sd *
                                                         p->estimator_batch_mass_sd), 4194304.0));
    }
    c->psi_a = est_k(decim * tb * 4.0 / m0);
    c->u_mom = est_k(1.0 / (decim * decim));
    c->th_k = cal->angle_k;
    c->th_wm = est_k(fs->wm * tb / (TWO_PI / 2.0));
    c->v_th = est_k(TWO_PI * rw / gr / (decim * tb) / 65536.0);
    c->conv_updates = (uint32_t)llround(p->estimator_converged_s / (decim * tb));
    c->brake_det = (int32_t)llround(p->estimator_brake_detect_mps2 * 16777216.0);
    c->carry_inv = p->estimator_grade_carry_m > 0.0
                   ? (int32_t)llround(fmin(65536.0 / p->estimator_grade_carry_m, 1073741824.0)) : 0;
    c->carry_max = (int32_t)llround(p->estimator_grade_carry_max_m * 65536.0);
    c->rest_blocks = (uint32_t)llround(p->estimator_rest_hold_s / tb);
    c->blend = (uint32_t)p->estimator_brake_blending;
    c->regen_m = est_k(p->brake_regen_decel_mps2 * (1.0 - p->estimator_brake_blend_margin));
    c->regen_w = (int32_t)llround(p->brake_regen_power_w * (1.0 - p->estimator_brake_blend_margin));
    c->z_dv = est_k(256.0 / tw);
    c->u_mean = est_k(1.0 / decim);
    c->u_win = est_k(1.0 / window);
    c->phi_u = est_k(65536.0 / m0);
    c->mg = est_k(g);
    c->s_x2 = est_k(64.0 / g);
    c->fz_a2 = est_k(p->vehicle_cg_to_rear_axle_m / l);
    c->fz_h = est_k(p->vehicle_cg_height_m / l);
    c->sw_pressed_blocks = (uint32_t)llround(p->estimator_switch_pressed_s / tb);
    c->sw_stops = (uint32_t)p->estimator_switch_stops;
    c->sw_sig_blocks = (uint32_t)llround(SWITCH_SIGNATURE_S / tb);
    c->sw_edge_max = (uint32_t)llround(1.0 / tb);
    c->sw_edge_w = (uint32_t)llround(1.0 / (tb * p->estimator_switch_chatter_hz));
    c->watch_e = (int32_t)llround(p->estimator_watch_innovation_mps2 * 16777216.0);
    c->watch_n = (uint32_t)fmax(1.0, floor(p->estimator_watch_s / (decim * tb) + 0.5));
    c->watch_lp = (int32_t)llround((1.0 - exp(-1.0 / (double)c->watch_n)) * 1073741824.0);
    fs->mass = readable_above(m_hi);
    fs->grade = readable_above(0.5);
    fs->fbrake = readable_above(2.0 * g * m_hi);
    c->o_vx = est_k(TWO_31 / 65536.0 / fs->vx);
    c->o_ax = est_k(TWO_31 / 16777216.0 / fs->ax);
    c->o_f = est_k(TWO_31 / 256.0 / fs->fx);
    c->o_fz = est_k(TWO_31 / 256.0 / fs->fzf);
    c->o_m = est_k(TWO_31 / 256.0 / fs->mass);
    c->o_fb = est_k(TWO_31 / 256.0 / fs->fbrake);
    c->o_grade = est_k(2.0 / fs->grade);   /* Q30 sin ~ grade in rad, to Q31 of FS */
    if (p->tyre_slip_stiffness > 0.0) {   /* the plant's tyre, mu = peak tanh(C slip / peak) */
        c->slip_k = est_k(p->tyre_peak_mu / p->tyre_slip_stiffness * 262144.0);
        c->slip_pk = est_k(p->tyre_peak_mu);
        c->slip_tbc = est_k(tb * p->tyre_slip_stiffness);
        c->slip_rear = (uint32_t)p->tyre_driven_axle;
        c->aw_th = est_k(TWO_PI * rw / gr / ((EST_AW_WIN * tb) * (EST_AW_WIN * tb)) / 256.0);
    }
    return 0;
}

/* The flux estimator's constants (calib.h obs_flux_calib_t; formats V = Q16 V, I = Q16 A, L =
 * Q24 Wb, K = Q16 degC) and the full scales of flux_Wb and magnet_C. The estimate's upper
 * bound keeps the torque's factor within Q31 inside the envelope that FS(Tm) was chosen for
 * (|tm_k_iq| + |tm_k_idiq| + 4 < 2^31), and at most 1.3 flux_wb; its lower 0.5 flux_wb. */
static int flux_build(const params_t *p, obs_calib_t *cal, obs_scales_t *fs, char *err,
                      size_t errlen)
{
    obs_flux_calib_t *c = &cal->flux;
    const double lam = p->motor_flux_wb, pp = p->motor_poles / 2.0, beta = p->motor_flux_temp_coeff_per_k;
    const double tb = (double)BG_TASK_DECIM / p->sensing_pwm_hz;
    const double k_room = (TWO_31 - 64.0 - fabs((double)cal->tm_k_idiq)) / (double)cal->tm_k_iq;
    const double hi = fmin(1.3, k_room), l24 = 16777216.0;
    if (hi <= 1.0) {
        return fail(err, errlen, "motor.flux_wb: internal: no room for the flux estimate in FS(Tm)");
    }
    c->period = (uint32_t)p->sensing_pwm_period_cnt;
    c->v_dc = est_k(p->sensing_vdc_full_scale_v / ldexp(1.0, (int)p->sensing_vdc_adc_bits) * 65536.0);
    c->v_pole = est_k(0.5 / p->sensing_pwm_period_cnt);
    c->v_dt = est_k(p->inverter_dead_time_s * p->inverter_switching_hz);
    c->v_drop = (int32_t)llround(p->inverter_device_drop_v * 65536.0);
    c->i_q15 = est_k(fs->id * 65536.0 / Q15_FS);
    c->rs = est_k(p->motor_rs_ohm);
    c->rs_t = (int32_t)llround(p->motor_rs_ref_temp_c * 65536.0);
    c->rs_a16 = (int32_t)llround(p->motor_rs_temp_coeff_per_k / 16.0 * 1073741824.0);
    c->we = est_k(fs->wm * pp / TWO_31 * 65536.0);
    c->half_ts = est_k(fs->wm * pp * 0.5 / p->sensing_pwm_hz / TWO_PI * TWO_32 / TWO_31);
    c->ld = est_k(p->motor_ld_h * 256.0);
    c->w_gate = (int32_t)llround(fmin(p->estimator_flux_min_speed_radps / fs->wm, 1.0) * TWO_31 - 1.0);
    c->flux0 = (int32_t)llround(lam * l24);
    c->flux_min = (int32_t)llround(0.5 * lam * l24);
    c->flux_max = (int32_t)floor(hi * lam * l24);
    c->g_min = (uint32_t)llround(fmin(tb / p->estimator_flux_filter_s, 0.5) * TWO_32);
    c->n_est = (uint32_t)fmax(round(p->estimator_flux_settle_s / tb), 1.0);
    c->tm_k = est_k((double)cal->tm_k_iq / (lam * l24));
    c->t_per_l = est_k(65536.0 / (beta * lam * l24));
    c->t_ref = (int32_t)llround(p->motor_flux_ref_temp_c * 65536.0);
    c->beta16 = (int32_t)llround(beta / 16.0 * 1073741824.0);
    c->learn = (uint32_t)p->estimator_flux_learn_delivery;
    fs->flux = readable_above(hi * lam);
    fs->magnet = 500.0;
    c->o_flux = est_k(TWO_31 / l24 / fs->flux);
    c->o_magnet = est_k(TWO_31 / 65536.0 / fs->magnet);
    if (fabs(c->rs_a16 * 4800.0) >= TWO_31 || fabs(c->beta16 * 4800.0) >= TWO_31) {
        return fail(err, errlen, "motor.rs_temp_coeff_per_k: internal: out of range");
    }
    return 0;
}

/* The axle loads the estimators can give (0 when they are off): at the heaviest mass they may
 * estimate (mass_max_ratio), its static share on the heavier axle and the load transfer of a
 * full-scale Fx. A car heavier than its params (a payload) has axle loads beyond the closed
 * forms' bound, which is at the params' mass: that FS(Fz) clipped them (a van with 40 % more
 * read 16.0 kN where its front axle carried 16.3). */
static double est_fz_bound(const params_t *p, double fs_fx)
{
    const double a1 = p->vehicle_cg_to_front_axle_m, a2 = p->vehicle_cg_to_rear_axle_m;
    if (p->estimator_enable == 0.0) {
        return 0.0;
    }
    return (p->estimator_mass_max_ratio * p->vehicle_mass_kg * p->vehicle_gravity_m_s2 *
            fmax(a1, a2) + p->vehicle_cg_height_m * fs_fx) / (a1 + a2);
}

int calibgen_build(const params_t *p, obs_calib_t *c, obs_scales_t *fs, char *err, size_t errlen)
{
    /* Parameters, SI. */
    const double m = p->vehicle_mass_kg, g = p->vehicle_gravity_m_s2, rw = p->vehicle_wheel_radius_m;
    const double gr = p->vehicle_gear_ratio, eta = p->vehicle_efficiency;
    const double jt = p->vehicle_inertia_total_kgm2, jw = p->vehicle_wheel_inertia_kgm2;
    const double jas = p->vehicle_axle_inertia_kgm2, phi = p->vehicle_road_angle_rad;
    const double a1 = p->vehicle_cg_to_front_axle_m, a2 = p->vehicle_cg_to_rear_axle_m;
    const double h = p->vehicle_cg_height_m, mu = p->vehicle_rolling_resistance;
    const double i_fs = p->sensing_current_full_scale_a, w_max = p->sensing_max_speed_radps;
    const double ts = 1.0 / p->sensing_pwm_hz;
    const unsigned adc_bits = (unsigned)p->sensing_adc_bits;
    const unsigned angle_bits = (unsigned)p->sensing_angle_bits;
    double kt, kair, jstar, dm, mm, cres, r1, r0, mgc, psi_max, tm_max, w2_max, dg;
    double wn, kp_ts, ki_ts2, w_max_u, e_jump_u, w_still_u, cw, tm_q, wm_q, w_q, vx_k, fz_c0;
    double alpha[OBS_LIN_N], beta[OBS_LIN_N], *fs_y[OBS_LIN_N];
    lin_si_t acf_si;
    range_t acf_r, fx_r = { 0.0, 0.0 };
    unsigned wm_shift, i;
    can_calib_t cc;
    static fmap_t fm;   /* 9 KB: not on the stack */
    double phi_max = 0.0;   /* the flux map's largest |Phi| (calib.h obs_fmap_t), Wb */

    memset(c, 0, sizeof *c);
    memset(fs, 0, sizeof *fs);
    if (m * rw * rw - jw <= 0.0) {
        return fail(err, errlen, "vehicle.wheel_inertia_kgm2: m Rw^2 - Jw must be > 0 (delta-m)");
    }
    if (a1 + a2 <= 0.0) {
        return fail(err, errlen, "vehicle.cg_to_front_axle_m: a1 + a2 must be > 0");
    }
    /* docs/observer.md step 3 */
    kt = 3.0 * p->motor_poles / 4.0;
    kair = 0.5 * p->vehicle_drag_coefficient * p->vehicle_air_density_kg_m3 *
           p->vehicle_frontal_area_m2;
    jstar = jt - jw / gr;
    dm = jt * gr * m / (m * rw * rw - jw);
    mm = m + dm;
    cres = m * g * (sin(phi) + mu);
    r1 = mu * m * g / mm;
    r0 = mu * m * g * cos(phi) / mm;
    mgc = m * g * cos(phi);
    dg = gr / rw;   /* dwm = (G/Rw) a_cf, (18) over (24) */
    /* a_cf (24) in Tm and W; then y = alpha Tm + beta a_cf for Tw (12), Tas (19), Fx (20) */
    acf_si.k1 = gr * eta / (rw * mm);
    acf_si.k2 = -kair * rw * rw / (gr * gr * mm);
    acf_si.k0 = -cres / mm;
    alpha[OBS_LIN_TW] = gr * eta;
    beta[OBS_LIN_TW] = -jstar * dg;
    alpha[OBS_LIN_TAS] = gr * eta;
    beta[OBS_LIN_TAS] = -(jstar - jas / gr) * dg;
    alpha[OBS_LIN_FX] = gr * eta / rw;
    beta[OBS_LIN_FX] = -jt / rw * dg;
    fs_y[OBS_LIN_AX] = &fs->ax;
    fs_y[OBS_LIN_TW] = &fs->tw;
    fs_y[OBS_LIN_TAS] = &fs->tas;
    fs_y[OBS_LIN_FX] = &fs->fx;

    /* Envelope |id|, |iq| <= I_fs, |wm| <= max_speed, and the full scales of the inputs; a flux
     * map's Phi adds to the flux of iq (its edge holds beyond its grid). */
    if (p->motor_flux_map[0] != '\0') {
        char why[400];
        if (fmap_read(p->motor_flux_map, &fm, why, sizeof why) != 0) {
            return fail(err, errlen, "flux_map: %s", why);
        }
        phi_max = fmap_phi_max(&fm, p);
    }
    psi_max = (FLUX_ROOM * p->motor_flux_wb + phi_max) * i_fs +
              fabs(p->motor_ld_h - p->motor_lq_h) * i_fs * i_fs;
    tm_max = kt * psi_max;
    w2_max = w_max * w_max;
    fs->id = fs->iq = i_fs;
    fs->tm = readable_above(tm_max);
    fs->wm = readable_above(w_max);
    fs->ww = fs->wm / gr;   /* exactly: ww_q31 = wm_q31, no product (calib.h) */
    fs->vx = readable_above(w_max * rw / gr);

    /* Angle-tracking PLL in turn32 (2^-32 turn) and turn32 per sample. */
    wn = TWO_PI * p->observer_speed_bandwidth_hz;
    kp_ts = 2.0 * p->observer_speed_damping * wn * ts;
    ki_ts2 = wn * wn * ts * ts;
    w_max_u = w_max * ts / TWO_PI * TWO_32;
    e_jump_u = w_max_u + 4.0 * ldexp(1.0, 32 - (int)angle_bits);
    if (e_jump_u >= TWO_32 / 4.0) {
        return fail(err, errlen, "sensing.max_speed_radps: max_speed * Ts + 4 angle counts = %.3g "
                    "turn per sample: the angle cannot be tracked beyond a quarter turn per sample",
                    e_jump_u / TWO_32);
    }
    if (w_max_u < 4096.0) {
        return fail(err, errlen, "sensing.max_speed_radps: max_speed * Ts = %.3g turn per sample "
                    "is below the speed resolution (needs >= 2^-20 turn per sample)",
                    w_max_u / TWO_32);
    }
    if (kp_ts >= 0.5) {
        return fail(err, errlen, "observer.speed_bandwidth_hz: Kp*Ts = 2 zeta wn Ts = %.3g must be "
                    "< 0.5 (the PLL is too fast for the sampling rate)", kp_ts);
    }
    if (ki_ts2 * TWO_32 < MIN_GAIN_LSB) {
        return fail(err, errlen, "observer.speed_bandwidth_hz: Ki*Ts^2 = (wn Ts)^2 = %.3g underflows "
                    "the PLL integrator (needs >= %.3g: raise the bandwidth or lower pwm_hz)",
                    ki_ts2, MIN_GAIN_LSB / TWO_32);
    }
    c->pll_kp = (int32_t)llround(kp_ts * TWO_32);
    c->pll_ki = (int32_t)llround(ki_ts2 * TWO_32);
    c->w_max = (int32_t)llround(w_max_u);
    c->e_jump = (uint32_t)llround(e_jump_u);
    /* |w - hi32(xi)| <= hi32(pll_kp e) + 1 for |e| <= e_jump (the floor of a 64-bit sum): with
     * |hi32(xi)| <= w_free neither speed limit can act. */
    {
        int64_t w_free = (int64_t)c->w_max - (((int64_t)c->pll_kp * c->e_jump + 0xFFFFFFFFLL) >> 32) - 2;
        if (w_free < 0) {
            return fail(err, errlen, "sensing.max_speed_radps: max_speed * Ts = %.3g turn per sample "
                        "is below Kp Ts times the jump threshold (%.3g): raise it, or lower "
                        "observer.speed_bandwidth_hz", w_max_u / TWO_32, kp_ts * e_jump_u / TWO_32);
        }
        c->w_free = (int32_t)w_free;
    }
    /* |w| < standstill Ts  <=>  |w| <= ceil(standstill Ts) - 1 for integer w */
    w_still_u = ceil(p->observer_standstill_speed_radps * ts / TWO_PI * TWO_32) - 1.0;
    c->w_still = (int32_t)fmin(fmax(w_still_u, 0.0), (double)c->w_max);
    /* wm_q31 = ((w << wm_shift) * wm_gain) / 2^30: the largest shift that keeps
     * w_max << shift below 2^31 leaves it >= 2^30, hence wm_gain <= wm_q31(w_max) < 2^31. */
    for (wm_shift = 0; ldexp((double)c->w_max, (int)wm_shift + 1) < TWO_31; wm_shift++) {
    }
    cw = TWO_PI / (TWO_32 * ts) / fs->wm * TWO_31;   /* wm_q31 per turn32/sample */
    c->wm_shift = wm_shift;
    c->wm_gain = (q31_t)llround(cw * ldexp(1.0, 30 - (int)wm_shift));
    wm_q = (double)c->w_max * cw + 4.0;         /* |wm_q31| */
    w_q = wm_q * wm_q / TWO_32 + 1.0;           /* |w_q30| */
    if (!in_q31((range_t){ -wm_q, wm_q })) {
        return fail(err, errlen, "sensing.max_speed_radps: internal: wm out of range");
    }

    /* Tm (6): Q31 factors of the Q30 products; |tm_q31| <= |A| + |B| + 4. */
    if (to_fixed(kt * p->motor_flux_wb * i_fs / fs->tm, 31, &c->tm_k_iq) != 0 ||
        to_fixed(kt * (p->motor_ld_h - p->motor_lq_h) * i_fs * i_fs / fs->tm, 31, &c->tm_k_idiq) != 0) {
        return fail(err, errlen, "motor.flux_wb: internal: Tm factors out of range");
    }
    tm_q = fabs((double)c->tm_k_iq) + fabs((double)c->tm_k_idiq) + 4.0 +
           ceil(kt * phi_max * i_fs / fs->tm * TWO_31);
    if (p->motor_flux_map[0] != '\0' &&
        fmap_compile(&fm, p, i_fs, kt * i_fs / fs->tm * TWO_31, &c->fmap, err, errlen) != 0) {
        return -1;
    }

    /* a_cf, and the full scale of ax: it covers every acceleration the standstill rule makes
     * (a_cf + 2 r1 moving backwards, a_cf + r1 -+ r0 at rest). */
    fs->ax = readable_above(lin_bound(&acf_si, tm_max, w2_max) +
                            fmax(0.0, fmax(fabs(acf_si.k0 + 2.0 * r1), fabs(acf_si.k0 + r1)) -
                                          fabs(acf_si.k0)));
    for (;;) {
        double spread;
        if (to_fixed(acf_si.k1 * fs->tm / fs->ax, 30, &c->lin[OBS_LIN_AX].k1) == 0 &&
            to_fixed(acf_si.k2 * fs->wm * fs->wm / fs->ax, 31, &c->lin[OBS_LIN_AX].k2) == 0 &&
            to_fixed(r1 / fs->ax, 31, &c->ax_r1) == 0 && to_fixed(r0 / fs->ax, 31, &c->ax_r0) == 0) {
            c->acf_k0 = (int64_t)llround(ldexp(acf_si.k0 / fs->ax, 61));
            spread = fabs((double)c->lin[OBS_LIN_AX].k1) * tm_q +
                     fabs((double)c->lin[OBS_LIN_AX].k2) * w_q;
            acf_r.lo = ((double)c->acf_k0 - spread) / 1073741824.0 - 4.0;
            acf_r.hi = ((double)c->acf_k0 + spread) / 1073741824.0;
            if (in_q31((range_t){ acf_r.lo + fmin(0.0, 2.0 * c->ax_r1) - c->ax_r0,
                                  acf_r.hi + fmax(0.0, 2.0 * c->ax_r1) + c->ax_r0 })) {
                break;
            }
        }
        fs->ax = readable_above(fs->ax);
    }

    /* Tw, Tas, Fx = alpha Tm + beta a_cf. The range check substitutes a_cf's own accumulator,
     * since Tm and a_cf move together (each factor alone may exceed 1). */
    for (i = OBS_LIN_TW; i < OBS_LIN_N; i++) {
        const lin_si_t y_si = { alpha[i] + beta[i] * acf_si.k1, beta[i] * acf_si.k2,
                                beta[i] * acf_si.k0 };
        *fs_y[i] = readable_above(fmax(lin_bound(&y_si, tm_max, w2_max), 1e-9));
        for (;;) {
            obs_lin_t *l = &c->lin[i];
            if (to_fixed(alpha[i] * fs->tm / *fs_y[i], 30, &l->k1) == 0 &&
                to_fixed(beta[i] * fs->ax / *fs_y[i], 30, &l->k2) == 0) {
                const obs_lin_t *a = &c->lin[OBS_LIN_AX];
                double k_tm = ((double)l->k1 + (double)l->k2 * a->k1 / 1073741824.0) / 1073741824.0;
                double k_w = (double)l->k2 * a->k2 / 1152921504606846976.0;   /* 2^60 */
                double k_0 = (double)l->k2 * (double)c->acf_k0 / 1152921504606846976.0;
                double spread = fabs(k_tm) * tm_q + fabs(k_w) * w_q +
                                fabs((double)l->k2) * 4.0 / 1073741824.0 + 4.0;
                range_t r = { k_0 - spread, k_0 + spread };
                if (in_q31(r)) {
                    if (i == OBS_LIN_FX) {
                        fx_r = r;
                    }
                    break;
                }
            }
            *fs_y[i] = readable_above(*fs_y[i]);
        }
    }

    /* dwm = (G/Rw) a_cf exactly, (18) over (24): FS(dwm) = (G/Rw) FS(ax), so dwm_q31 = acf_q31. */
    fs->dwm = dg * fs->ax;

    /* Fzf = c0 - (h/L) Fx, Fzr = m g cos(phi) - Fzf: one full scale for both. */
    fz_c0 = a2 * mgc / (a1 + a2);
    {
        const lin_si_t fx_si = { alpha[OBS_LIN_FX] + beta[OBS_LIN_FX] * acf_si.k1,
                                 beta[OBS_LIN_FX] * acf_si.k2, beta[OBS_LIN_FX] * acf_si.k0 };
        const lin_si_t fzf_si = { -h / (a1 + a2) * fx_si.k1, -h / (a1 + a2) * fx_si.k2,
                                  fz_c0 - h / (a1 + a2) * fx_si.k0 };
        const lin_si_t fzr_si = { -fzf_si.k1, -fzf_si.k2, mgc - fzf_si.k0 };
        fs->fzf = readable_above(fmax(fmax(lin_bound(&fzf_si, tm_max, w2_max),
                                           lin_bound(&fzr_si, tm_max, w2_max)),
                                      est_fz_bound(p, fs->fx)));
    }
    for (;;) {
        if (to_fixed(-h / (a1 + a2) * fs->fx / fs->fzf, 30, &c->fzf_k) == 0) {
            double k = (double)c->fzf_k / 1073741824.0, sum = mgc / fs->fzf * TWO_31;
            double k0, lo, hi;
            c->fzf_k0 = (int64_t)llround(ldexp(fz_c0 / fs->fzf, 61));
            k0 = (double)c->fzf_k0 / 1073741824.0;
            lo = k0 + fmin(k * fx_r.lo, k * fx_r.hi) - 4.0;
            hi = k0 + fmax(k * fx_r.lo, k * fx_r.hi);
            if (in_q31((range_t){ lo, hi }) && in_q31((range_t){ sum - hi, sum - lo })) {
                break;
            }
        }
        fs->fzf = readable_above(fs->fzf);
    }
    fs->fzr = fs->fzf;
    c->fz_sum = (uint32_t)(int64_t)llround(mgc / fs->fzf * TWO_31);   /* modulo 2^32 */

    /* vx accumulator: 2^-32 of a vx LSB. */
    vx_k = fs->ax * ts / fs->vx * TWO_32;
    if (vx_k < MIN_GAIN_LSB) {
        return fail(err, errlen, "sensing.pwm_hz: the vx integrator step FS(ax) Ts / FS(vx) = %.3g "
                    "underflows (needs >= %.3g)", vx_k / TWO_32, MIN_GAIN_LSB / TWO_32);
    }
    c->vx_k = (int32_t)llround(vx_k);
    /* one more step from vx_lim moves the high word by at most vx_k / 2 + 1 */
    c->vx_lim = 0x7FFFFFFF - 3 - c->vx_k / 2;

    c->i0_lim_q15 = (int32_t)llround(fmin(p->observer_i0_threshold_a / i_fs * Q15_FS, 32767.0));
    c->pwm_hz = (uint32_t)llround(p->sensing_pwm_hz);
    c->adc_bits = adc_bits;
    c->angle_bits = angle_bits;
    c->pole_pairs = (uint32_t)llround(p->motor_poles / 2.0);
    c->adc_shift = 16u - adc_bits;
    c->adc_k = 1u << (c->adc_shift + 2u);
    c->adc_off = -131072;
    c->adc_rail = (1u << adc_bits) - 2u;
    c->angle_shift = 32u - angle_bits;
    c->angle_k = 1u << c->angle_shift;
    c->angle_half = c->angle_k / 2u;
    if (est_build(p, dm, c, fs, err, errlen) != 0 || flux_build(p, c, fs, err, errlen) != 0) {
        return -1;
    }
    c->version = OBS_CALIB_VERSION;
    c->size = (uint32_t)sizeof *c;
    c->crc32 = crc32_ieee(c, (uint32_t)offsetof(obs_calib_t, crc32));
    fs->flags = 0;
    /* The CAN output's constants follow from the same params: refuse what it cannot carry. */
    return can_calib_build(p, fs, &cc, err, errlen);
}

/* An int64 / int32 as a C constant (the most negative value has no literal). */
static void put_i64(FILE *f, int64_t v)
{
    if (v == INT64_MIN) {
        fputs("(-9223372036854775807LL - 1)", f);
    } else {
        fprintf(f, "%lldLL", (long long)v);
    }
}
static void put_i32(FILE *f, int32_t v)
{
    if (v == INT32_MIN) {
        fputs("(-2147483647 - 1)", f);
    } else {
        fprintf(f, "%ld", (long)v);
    }
}

/* The estimators' and the flux estimator's fields as designated initialisers (inside `.est = {
 * ... }` and `.flux = { ... }`), by kind: the struct `c` of the function they are used in. */
#define EU(field) fprintf(f, "        ." #field " = %luu,\n", (unsigned long)c->field);
#define ES(field) fputs("        ." #field " = ", f); put_i32(f, c->field); fputs(",\n", f);
#define EK(field) fputs("        ." #field " = { ", f); put_i32(f, c->field.k); \
                  fprintf(f, ", %luu },\n", (unsigned long)c->field.sh);
static void est_write_c(FILE *f, const obs_est_calib_t *c)
{
    EST_CALIB_FIELDS(EU, ES, EK)
}

static void flux_write_c(FILE *f, const obs_flux_calib_t *c)
{
    FLUX_CALIB_FIELDS(EU, ES, EK)
}
#undef EU
#undef ES
#undef EK

/* n int16 values as a brace list. */
static void put_i16s(FILE *f, const int16_t *v, unsigned n)
{
    unsigned k;
    fputs("{", f);
    for (k = 0; k < n; k++) {
        fprintf(f, "%s%d", k == 0u ? " " : ", ", (int)v[k]);
    }
    fputs(" }", f);
}

/* The flux map (none: left out, all zeros). */
static void fmap_write_c(FILE *f, const obs_fmap_t *m)
{
    unsigned i;
    if (m->n_id == 0u) {
        return;
    }
    fprintf(f, "    .fmap = {\n        .n_id = %uu,\n        .n_iq = %uu,\n        .sh = %uu,\n"
            "        .id_ax = ", (unsigned)m->n_id, (unsigned)m->n_iq, (unsigned)m->sh);
    put_i16s(f, m->id_ax, m->n_id);
    fputs(",\n        .iq_ax = ", f);
    put_i16s(f, m->iq_ax, m->n_iq);
    fputs(",\n        .phi = {\n", f);
    for (i = 0; i < m->n_id; i++) {
        fputs("            ", f);
        put_i16s(f, m->phi[i], m->n_iq);
        fputs(",\n", f);
    }
    fputs("        },\n    },\n", f);
}

int calibgen_write_c(FILE *f, const obs_calib_t *c, const obs_scales_t *fs)
{
    static const char *const lin_names[OBS_LIN_N] = { "a_cf", "Tw", "Tas", "Fx" };
    unsigned i;
    fputs("/* The observer calibration, generated by the calibration compiler (build/host/calib\n"
          " * --out-c): do not edit. Full scales, the SI value that Q15/Q31 1.0 stands for:\n", f);
#define X(name, col, unit) fprintf(f, " *   %-11s %14.9g %s\n", col, fs->name, unit);
    SIGNALS(X)
#undef X
    fputs(" */\n#include \"calib.h\"\n\nconst obs_calib_t obs_calib = {\n", f);
    fprintf(f, "    .version = %luu,\n    .size = %luu,\n    .acf_k0 = ",
            (unsigned long)c->version, (unsigned long)c->size);
    put_i64(f, c->acf_k0);
    fputs(",\n    .fzf_k0 = ", f);
    put_i64(f, c->fzf_k0);
    fputs(",\n    .lin = {\n", f);
    for (i = 0; i < OBS_LIN_N; i++) {
        fputs("        { ", f);
        put_i32(f, c->lin[i].k1);
        fputs(", ", f);
        put_i32(f, c->lin[i].k2);
        fprintf(f, " },   /* %s */\n", lin_names[i]);
    }
    fputs("    },\n", f);
#define U(field) fprintf(f, "    ." #field " = %luu,\n", (unsigned long)c->field)
#define S(field) (fputs("    ." #field " = ", f), put_i32(f, c->field), fputs(",\n", f))
    U(adc_rail); U(adc_k); S(adc_off); U(angle_k); U(angle_half); U(pole_pairs); S(i0_lim_q15);
    S(tm_k_iq); S(tm_k_idiq);
    S(pll_ki); S(pll_kp); S(w_max); S(w_free); S(w_still); U(wm_shift); S(wm_gain);
    S(fzf_k); U(fz_sum); S(vx_k); S(vx_lim);
    U(e_jump); S(ax_r1); S(ax_r0);
    U(adc_shift); U(angle_shift); U(pwm_hz); U(adc_bits); U(angle_bits);
    fputs("    .est = {\n", f);
    est_write_c(f, &c->est);
    fputs("    },\n    .flux = {\n", f);
    flux_write_c(f, &c->flux);
    fputs("    },\n", f);
    fmap_write_c(f, &c->fmap);
    U(crc32);
#undef U
#undef S
    fputs("};\n", f);
    return ferror(f) ? -1 : 0;
}

void calibgen_to_si(const obs_output_t *o, const obs_scales_t *fs, est_t *e)
{
    e->id = o->id_q15 / Q15_FS * fs->id;
    e->iq = o->iq_q15 / Q15_FS * fs->iq;
#define Q31_SI(name) e->name = o->name##_q31 / TWO_31 * fs->name
    Q31_SI(tm); Q31_SI(wm); Q31_SI(ww); Q31_SI(dwm); Q31_SI(tw); Q31_SI(tas);
    Q31_SI(fx); Q31_SI(fzf); Q31_SI(fzr); Q31_SI(ax); Q31_SI(vx);
    Q31_SI(mass); Q31_SI(grade); Q31_SI(fbrake); Q31_SI(flux); Q31_SI(magnet);
#undef Q31_SI
    e->flags = o->status;
}
