/* The double reference against the invariants of EQUATIONS.md, numbers worked by hand from it,
 * and the speed-observer behaviour docs/observer.md states. Inputs are built here from
 * physical currents and angles (inverse Park/Clarke, ADC and encoder quantisation), not with
 * any function of the code under test. */
#include "check.h"
#include "reference.h"

#include <math.h>
#include <string.h>

#define PI 3.14159265358979323846

/* ---- input generation ----------------------------------------------------------------------- */

static uint16_t adc_count(const params_t *p, double i_a)
{
    double half = ldexp(1.0, (int)p->sensing_adc_bits - 1);
    double c = floor(i_a / p->sensing_current_full_scale_a * half + half + 0.5);
    if (c < 0.0) {
        c = 0.0;
    }
    if (c > 2.0 * half - 1.0) {
        c = 2.0 * half - 1.0;
    }
    return (uint16_t)c;
}

static uint32_t counts_per_turn(const params_t *p)
{
    return 1u << (unsigned)p->sensing_angle_bits;
}

/* The sensor count of a mechanical angle (any real value): the cell that holds it, as an
 * encoder counts (README "File formats": floor). */
static uint16_t angle_count(const params_t *p, double theta_m)
{
    double n = (double)counts_per_turn(p);
    double c = floor(theta_m / (2.0 * PI) * n);
    c -= n * floor(c / n);
    return (uint16_t)c;
}

/* A sample with rotor-frame currents id, iq at sensor count theta_cnt: the electrical angle is
 * the centre of the count's cell, as docs/observer.md reads a count. */
static obs_sample_t sample_dq(const params_t *p, double id, double iq, uint16_t theta_cnt,
                              int three_phase)
{
    obs_sample_t s;
    double th_e = (p->motor_poles / 2.0) * 2.0 * PI * (theta_cnt + 0.5) / (double)counts_per_turn(p);
    double ial = id * cos(th_e) - iq * sin(th_e);
    double ibe = id * sin(th_e) + iq * cos(th_e);
    memset(&s, 0, sizeof s);
    s.ia_cnt = adc_count(p, ial);
    s.ib_cnt = adc_count(p, -0.5 * ial + 0.5 * sqrt(3.0) * ibe);
    s.ic_cnt = adc_count(p, -0.5 * ial - 0.5 * sqrt(3.0) * ibe);
    s.theta_cnt = theta_cnt;
    s.three_phase = (uint16_t)three_phase;
    return s;
}

static double adc_lsb_a(const params_t *p)
{
    return p->sensing_current_full_scale_a / ldexp(1.0, (int)p->sensing_adc_bits - 1);
}

/* A parameter set away from every default (grade, asymmetric axles, losses, inertias). */
static void odd_params(params_t *p)
{
    params_defaults(p);
    p->vehicle_road_angle_rad = 0.08;
    p->vehicle_cg_to_front_axle_m = 1.1;
    p->vehicle_cg_to_rear_axle_m = 1.6;
    p->vehicle_cg_height_m = 0.55;
    p->vehicle_efficiency = 0.93;
    p->vehicle_wheel_inertia_kgm2 = 1.7;
    p->vehicle_axle_inertia_kgm2 = 0.12;
    p->vehicle_mass_kg = 1720.0;
}

/* M = m + Jtotal G m / (m Rw^2 - Jw), written out here from EQUATIONS.md. */
static double hand_M(const params_t *p)
{
    double m = p->vehicle_mass_kg, rw = p->vehicle_wheel_radius_m;
    return m + p->vehicle_inertia_total_kgm2 * p->vehicle_gear_ratio * m /
                   (m * rw * rw - p->vehicle_wheel_inertia_kgm2);
}

#define REL(x) (1e-9 * (1.0 + fabs(x)))

/* ---- derived constants ---------------------------------------------------------------------- */

TEST(ref_hand_numbers_with_defaults)
{
    params_t p;
    ref_derived_t d;
    params_defaults(&p);
    ref_derive(&p, &d);
    CHECK_NEAR(d.kair_kg_m, 0.47329, 0.000005);   /* EQUATIONS.md "Derived" */
    CHECK_NEAR(d.dm_kg, 246.50, 0.005);
    CHECK_NEAR(d.m_eff_kg, 1450.0 + 246.50, 0.005);
    CHECK_NEAR(d.ts_s, 50e-6, 1e-15);
    CHECK_NEAR(d.kt, 6.0, 0);                     /* 3 P / 4 with P = 8 */
    /* rolling term mu g m / M = 0.013 * 9.81 * 1450 / 1696.50 = 0.109 m/s^2 ("about 0.11") */
    CHECK_NEAR(d.r1_mps2, 0.013 * 9.81 * 1450.0 / 1696.50, 1e-6);
}

TEST(ref_init_rejects_invalid_params)
{
    params_t p;
    ref_t r;
    params_defaults(&p);
    p.vehicle_efficiency = 0.0;
    CHECK(ref_init(&r, &p) == -1);
    params_defaults(&p);
    CHECK(ref_init(&r, &p) == 0);
}

/* ---- the closed forms --------------------------------------------------------------------- */

/* Operating points spread over the envelope, both signs. */
static const double pts[][3] = {
    /* id_A, iq_A, wm_radps */
    { 0.0, 0.0, 0.0 },      { -50.0, 200.0, 120.0 }, { -300.0, 500.0, 800.0 },
    { 0.0, -250.0, 400.0 }, { 100.0, 50.0, -300.0 }, { -120.0, -400.0, -900.0 },
};

TEST(ref_ax_balance_and_torque)
{
    params_t p;
    size_t i, k;
    for (k = 0; k < 2; k++) {
        if (k == 0) {
            params_defaults(&p);
        } else {
            odd_params(&p);
        }
        for (i = 0; i < sizeof pts / sizeof pts[0]; i++) {
            est_t o;
            double id = pts[i][0], iq = pts[i][1], wm = pts[i][2];
            double m = p.vehicle_mass_kg, g = p.vehicle_gravity_m_s2, rw = p.vehicle_wheel_radius_m;
            double gr = p.vehicle_gear_ratio, phi = p.vehicle_road_angle_rad;
            double kair = 0.5 * p.vehicle_drag_coefficient * p.vehicle_air_density_kg_m3 *
                          p.vehicle_frontal_area_m2;
            double vx = wm * rw / gr;
            double tm = 3.0 * p.motor_poles / 4.0 *
                        (p.motor_flux_wb * iq + (p.motor_ld_h - p.motor_lq_h) * id * iq);   /* (6) */
            double resist = m * g * sin(phi) + p.vehicle_rolling_resistance * m * g + kair * vx * fabs(vx);
            ref_closed_forms(&p, id, iq, wm, &o);
            CHECK_NEAR(o.tm, tm, REL(tm));
            /* (17): ax M = (G eta / Rw) Tm - resistances */
            CHECK_NEAR(o.ax * hand_M(&p), gr * p.vehicle_efficiency / rw * tm - resist, 1e-6);
            CHECK_NEAR(o.ww, wm / gr, REL(wm));
            CHECK_NEAR(o.id, id, 0);
            CHECK_NEAR(o.iq, iq, 0);
        }
    }
}

TEST(ref_13_and_20_agree_with_18)
{
    params_t p;
    size_t i, k;
    for (k = 0; k < 2; k++) {
        if (k == 0) {
            params_defaults(&p);
        } else {
            odd_params(&p);
        }
        for (i = 0; i < sizeof pts / sizeof pts[0]; i++) {
            est_t o;
            double m = p.vehicle_mass_kg, g = p.vehicle_gravity_m_s2, rw = p.vehicle_wheel_radius_m;
            double gr = p.vehicle_gear_ratio, eta = p.vehicle_efficiency, phi = p.vehicle_road_angle_rad;
            double jt = p.vehicle_inertia_total_kgm2, jas = p.vehicle_axle_inertia_kgm2;
            double jstar = jt - p.vehicle_wheel_inertia_kgm2 / gr;
            double kair = 0.5 * p.vehicle_drag_coefficient * p.vehicle_air_density_kg_m3 *
                          p.vehicle_frontal_area_m2;
            double wm = pts[i][2];
            double w_rw_g = wm * rw / gr;
            double dwm, fx13, tw12, tas;
            ref_closed_forms(&p, pts[i][0], pts[i][1], wm, &o);
            /* (18), with the air term opposing motion */
            dwm = gr / (rw * hand_M(&p)) *
                  ((gr * eta / rw) * o.tm - m * g * (sin(phi) + p.vehicle_rolling_resistance) -
                   kair * w_rw_g * fabs(w_rw_g));
            fx13 = (gr * eta / rw) * o.tm - (jt / rw) * dwm;      /* (13) */
            tw12 = gr * eta * o.tm - jstar * dwm;                 /* (12) */
            tas = gr * eta * o.tm - (jstar - jas / gr) * dwm;     /* (19) before substitution */
            CHECK_NEAR(o.dwm, dwm, 1e-9 * (1.0 + fabs(dwm)));
            CHECK_NEAR(o.fx, fx13, 1e-8 * (1.0 + fabs(fx13)));
            CHECK_NEAR(o.tw, tw12, 1e-8 * (1.0 + fabs(tw12)));
            CHECK_NEAR(o.tas, tas, 1e-8 * (1.0 + fabs(tas)));
            /* dwm = (G / Rw) ax: the wheel and the car accelerate together */
            CHECK_NEAR(o.dwm, gr / rw * o.ax, 1e-9 * (1.0 + fabs(dwm)));
        }
    }
}

TEST(ref_fx_at_rest_is_c_fx)
{
    params_t p;
    est_t o;
    double c_fx;
    odd_params(&p);
    ref_closed_forms(&p, 0.0, 0.0, 0.0, &o);
    c_fx = p.vehicle_mass_kg * p.vehicle_gravity_m_s2 * p.vehicle_inertia_total_kgm2 *
           p.vehicle_gear_ratio * (sin(p.vehicle_road_angle_rad) + p.vehicle_rolling_resistance) /
           (p.vehicle_wheel_radius_m * p.vehicle_wheel_radius_m * hand_M(&p));
    CHECK_NEAR(o.fx, c_fx, 1e-9);
    CHECK_NEAR(o.tm, 0.0, 0);
}

/* ---- the stepped observer ------------------------------------------------------------------- */

/* A drive with changing currents and an accelerating, then braking rotor. For every sample
 * calls check(p, out) and returns the number of samples. */
typedef void (*sample_check_fn)(const params_t *p, const est_t *o);

static int drive(const params_t *p, int three_phase, sample_check_fn check)
{
    ref_t r;
    est_t o;
    double ts = 1.0 / p->sensing_pwm_hz, theta = 0.0, w = 0.0;
    int k, n = (int)(0.6 / ts);
    CHECK(ref_init(&r, p) == 0);
    for (k = 0; k < n; k++) {
        double t = k * ts;
        double alpha = t < 0.4 ? 900.0 : -1500.0;
        double iq = 400.0 * sin(7.0 * t) + 100.0, id = -150.0 * sin(3.0 * t);
        obs_sample_t s;
        w += alpha * ts;
        theta += w * ts;
        s = sample_dq(p, id, iq, angle_count(p, theta), three_phase);
        ref_step(&r, &s, &o);
        check(p, &o);
    }
    return n;
}

static void check_fz_sum(const params_t *p, const est_t *o)
{
    double mg = p->vehicle_mass_kg * p->vehicle_gravity_m_s2 * cos(p->vehicle_road_angle_rad);
    CHECK_NEAR(o->fzf + o->fzr, mg, 1e-9 * mg);
}

static void check_fz_symmetric(const params_t *p, const est_t *o)
{
    double mg = p->vehicle_mass_kg * p->vehicle_gravity_m_s2;
    double h_l = p->vehicle_cg_height_m / (p->vehicle_cg_to_front_axle_m + p->vehicle_cg_to_rear_axle_m);
    CHECK_NEAR(o->fzf - mg / 2.0, -h_l * o->fx, 1e-9 * mg);
}

TEST(ref_fz_sum_every_sample)
{
    params_t p;
    params_defaults(&p);
    CHECK(drive(&p, 0, check_fz_sum) > 0);
    odd_params(&p);
    CHECK(drive(&p, 1, check_fz_sum) > 0);
}

TEST(ref_fz_symmetric_axles)
{
    params_t p;
    params_defaults(&p);   /* a1 = a2 = 1.4 m */
    CHECK(drive(&p, 0, check_fz_symmetric) > 0);
    p.vehicle_road_angle_rad = 0.0;
    p.vehicle_cg_height_m = 0.8;
    CHECK(drive(&p, 1, check_fz_symmetric) > 0);
}

TEST(ref_standstill_stays_at_rest)
{
    params_t p;
    ref_t r;
    est_t o;
    int k, moved = 0;
    params_defaults(&p);
    CHECK(ref_init(&r, &p) == 0);
    for (k = 0; k < 20000; k++) {
        obs_sample_t s = sample_dq(&p, 0.0, 0.0, 1234, 0);
        ref_step(&r, &s, &o);
        moved |= o.vx != 0.0 || !(o.flags & OBS_ST_STANDSTILL);
    }
    CHECK(!moved);
    /* a forward torque below static friction: 10 A gives a drive force
     * (G/Rw) (3P/4) lambda_f iq = 20.35 * 6 * 0.071 * 10 = 86.7 N < mu m g = 184.9 N */
    ref_reset(&r);
    for (k = 0; k < 20000; k++) {
        obs_sample_t s = sample_dq(&p, 0.0, 10.0, 1234, 0);
        ref_step(&r, &s, &o);
        moved |= o.vx != 0.0;
    }
    CHECK(!moved);
    /* 40 A (347 N) moves it forward: ax = (347 - 184.9) / 1696.5 */
    ref_reset(&r);
    {
        obs_sample_t s = sample_dq(&p, 0.0, 40.0, 1234, 0);
        est_t e;
        ref_step(&r, &s, &o);
        ref_closed_forms(&p, o.id, o.iq, 0.0, &e);
        CHECK(o.vx > 0.0);
        CHECK(!(o.flags & OBS_ST_STANDSTILL));
        /* at rest: ax = a_cf + r1 - r0 = a_cf on a flat road */
        CHECK_NEAR(o.ax, e.ax, 1e-12);
        CHECK_NEAR(o.vx, e.ax * 50e-6, 1e-15);
    }
}

TEST(ref_no_reverse_with_forward_torque)
{
    params_t p;
    ref_t r;
    est_t o;
    double ts, min_vx = 0.0, max_vx = 0.0;
    int k, n;
    params_defaults(&p);
    ts = 1.0 / p.sensing_pwm_hz;
    n = (int)(12.0 / ts);
    CHECK(ref_init(&r, &p) == 0);
    for (k = 0; k < n; k++) {
        /* 1 s of 150 A (to 0.66 m/s), then a weak forward 5 A that cannot hold the speed:
         * it coasts down at (185 - 43) N / 1696.5 kg and stops after about 8 s */
        double iq = k * ts < 1.0 ? 150.0 : 5.0;
        obs_sample_t s = sample_dq(&p, 0.0, iq, 300, 1);
        ref_step(&r, &s, &o);
        min_vx = fmin(min_vx, o.vx);
        max_vx = fmax(max_vx, o.vx);
    }
    CHECK(max_vx > 0.5);
    CHECK(min_vx >= 0.0);
    CHECK_NEAR(o.vx, 0.0, 0);
    CHECK(o.flags & OBS_ST_STANDSTILL);
}

TEST(ref_reverse_motion_and_stop)
{
    /* Backward drive: rolling resistance now pushes forward, ax = a_cf + 2 mu g m / M; a weak
     * backward torque afterwards lets the car stop, and it does not turn forward. */
    params_t p;
    ref_t r;
    est_t o, cf;
    double ts, max_vx = 0.0, min_vx = 0.0;
    int k, n, checked = 0;
    params_defaults(&p);
    ts = 1.0 / p.sensing_pwm_hz;
    n = (int)(12.0 / ts);
    CHECK(ref_init(&r, &p) == 0);
    for (k = 0; k < n; k++) {
        double iq = k * ts < 1.0 ? -150.0 : -5.0;
        obs_sample_t s = sample_dq(&p, 0.0, iq, 300, 0);
        double vx_before = r.vx_mps;
        ref_step(&r, &s, &o);
        ref_closed_forms(&p, o.id, o.iq, o.wm, &cf);
        CHECK_NEAR(o.ax, cf.ax, 1e-12);   /* the output is always (24) */
        if (vx_before < 0.0 && o.vx < 0.0) {
            /* what was integrated; 1e-9: vx differences of ~5e-6 m/s carry ~2e-16 of rounding */
            CHECK_NEAR((o.vx - vx_before) / ts, cf.ax + 2.0 * 0.013 * 9.81 * 1450.0 / hand_M(&p), 1e-9);
            checked++;
        }
        min_vx = fmin(min_vx, o.vx);
        max_vx = fmax(max_vx, o.vx);
    }
    CHECK(checked > 1000);
    CHECK(min_vx < -0.5);
    CHECK(max_vx <= 0.0);
    CHECK_NEAR(o.vx, 0.0, 0);
}

TEST(ref_static_friction_on_a_grade)
{
    /* On a 0.3 rad grade, at rest: the car starts uphill once the drive force exceeds
     * m g sin(phi) + mu m g cos(phi) (not mu m g), and then the integrated ax M (vx / Ts after
     * one step from rest) is the excess. */
    params_t p;
    ref_t r;
    est_t o;
    double m = 1450.0, g = 9.81, phi = 0.3, mu = 0.013;
    double f_per_a = 8.75 / 0.43 * 6.0 * 0.071;   /* (G eta / Rw) (3P/4) lambda_f, N per A */
    double iq = (m * g * sin(phi) + 0.98 * mu * m * g) / f_per_a;   /* 0.98 > cos 0.3 = 0.955 */
    obs_sample_t s;
    double ts;
    params_defaults(&p);
    p.vehicle_road_angle_rad = phi;
    ts = 1.0 / p.sensing_pwm_hz;
    CHECK(ref_init(&r, &p) == 0);
    s = sample_dq(&p, 0.0, iq, 700, 0);
    ref_step(&r, &s, &o);
    CHECK(o.vx > 0.0);
    /* (the drive force from Tm: the quantised id is not exactly 0) */
    CHECK_NEAR(o.vx / ts * hand_M(&p), 8.75 / 0.43 * o.tm - m * g * sin(phi) - mu * m * g * cos(phi), 1e-6);
    /* just the grade force: held */
    ref_reset(&r);
    s = sample_dq(&p, 0.0, m * g * sin(phi) / f_per_a, 700, 0);
    ref_step(&r, &s, &o);
    CHECK_NEAR(o.vx, 0.0, 0);
    /* no torque: it rolls back, the static friction taken off the grade force */
    ref_reset(&r);
    s = sample_dq(&p, 0.0, 0.0, 700, 0);
    ref_step(&r, &s, &o);
    CHECK(o.vx < 0.0);
    CHECK_NEAR(o.vx / ts * hand_M(&p), -m * g * sin(phi) + mu * m * g * cos(phi), 1e-6);
}

/* ---- the speed observer ------------------------------------------------------------------- */

TEST(ref_pll_speed_step_response)
{
    /* A 30 rad/s step (small enough that the innovation stays under the jump threshold).
     * Continuous type-2 loop with zeta = 1: w_hat / w = 1 - exp(-wn t) (1 - wn t). */
    params_t p;
    ref_t r;
    est_t o;
    const double w = 30.0;
    double wn, ts, settle_s = -1.0, max_dev = 0.0, sum_e = 0.0;
    int k, n, jumps = 0, nsum = 0;
    params_defaults(&p);
    p.sensing_angle_bits = 16;   /* small quantisation, so the loop dynamics show */
    wn = 2.0 * PI * p.observer_speed_bandwidth_hz;
    ts = 1.0 / p.sensing_pwm_hz;
    n = (int)(0.1 / ts);
    CHECK(ref_init(&r, &p) == 0);
    /* tracking at rest first: the step is the loop's, not the start's (docs/observer.md) */
    for (k = 0; k < 100; k++) {
        obs_sample_t s = sample_dq(&p, 0.0, 0.0, angle_count(&p, 0.0), 0);
        ref_step(&r, &s, &o);
    }
    for (k = 0; k < n; k++) {
        double t = k * ts;
        obs_sample_t s = sample_dq(&p, 0.0, 0.0, angle_count(&p, w * t), 0);
        double x, theory;
        ref_step(&r, &s, &o);
        jumps += (o.flags & OBS_ST_ANGLE_JUMP) != 0;
        /* the estimate made at sample k predicts the angle half a sample on */
        x = wn * (t + ts / 2.0);
        theory = w * (1.0 - exp(-x) * (1.0 - x));
        max_dev = fmax(max_dev, fabs(r.w_hat_radps - theory));
        if (fabs(r.w_hat_radps - w) > 0.02 * w) {
            settle_s = -1.0;
        } else if (settle_s < 0.0) {
            settle_s = t;
        }
        if (t > 0.06) {
            sum_e += r.e_rad;
            nsum++;
        }
    }
    CHECK_EQ_INT(jumps, 0);
    /* the sampled loop differs from the continuous one by O(wn Ts) = 1.6 % of the step */
    CHECK(max_dev < 0.03 * w);
    /* 2 % settling of 1 - exp(-x)(1 - x) is at x = 5.3 (16.9 ms at 50 Hz); docs/observer.md
     * quotes the rule of thumb 4 / (zeta wn) = 12.7 ms. */
    CHECK(settle_s > 0.015 && settle_s < 0.019);
    /* type 2: no steady angle error at constant speed (mean innovation well under 1 LSB) */
    CHECK_NEAR(sum_e / nsum, 0.0, 0.1 * 2.0 * PI / 65536.0);
    CHECK_NEAR(o.wm, w, 0.01 * w);
}

TEST(ref_pll_constant_acceleration_lag)
{
    /* alpha = 1000 rad/s^2 from rest: the innovation settles at alpha / wn^2, the speed has
     * no steady error (the estimate of sample k is the speed half a sample on). */
    params_t p;
    ref_t r;
    est_t o;
    const double alpha = 1000.0;
    double wn, ts, sum_e = 0.0, sum_w = 0.0;
    int k, n, nsum = 0, jumps = 0;
    params_defaults(&p);
    p.sensing_angle_bits = 16;
    wn = 2.0 * PI * p.observer_speed_bandwidth_hz;
    ts = 1.0 / p.sensing_pwm_hz;
    n = (int)(0.3 / ts);
    CHECK(ref_init(&r, &p) == 0);
    for (k = 0; k < n; k++) {
        double t = k * ts;
        obs_sample_t s = sample_dq(&p, 0.0, 0.0, angle_count(&p, 0.5 * alpha * t * t), 0);
        ref_step(&r, &s, &o);
        jumps += (o.flags & OBS_ST_ANGLE_JUMP) != 0;
        if (t > 0.1) {
            sum_e += r.e_rad;
            sum_w += r.w_hat_radps - alpha * (t + ts / 2.0);
            nsum++;
        }
    }
    CHECK_EQ_INT(jumps, 0);
    CHECK_NEAR(sum_e / nsum, alpha / (wn * wn), 0.01 * alpha / (wn * wn));   /* 0.01013 rad */
    CHECK_NEAR(sum_w / nsum, 0.0, 0.01);
    CHECK_NEAR(o.wm, alpha * 0.3, 1.0);
}

TEST(ref_pll_standstill_toggle_reads_zero)
{
    /* The angle toggling between two counts: the PLL jitters, the output speed is exactly 0. */
    params_t p;
    ref_t r;
    est_t o;
    int k, nonzero = 0, flagged = 0;
    double peak = 0.0;
    params_defaults(&p);
    CHECK(ref_init(&r, &p) == 0);
    for (k = 0; k < 40000; k++) {
        obs_sample_t s = sample_dq(&p, 0.0, 0.0, (uint16_t)(k % 2 == 0 ? 100 : 101), 0);
        ref_step(&r, &s, &o);
        nonzero += o.wm != 0.0 || o.ww != 0.0;
        flagged += (o.flags & (OBS_ST_ANGLE_JUMP | OBS_ST_SPEED_LIMIT)) != 0;
        peak = fmax(peak, fabs(r.w_hat_radps));
    }
    CHECK_EQ_INT(nonzero, 0);
    CHECK_EQ_INT(flagged, 0);
    CHECK(peak > 0.0);   /* the PLL itself does see the jitter */
    CHECK(peak < p.observer_standstill_speed_radps);
    CHECK_NEAR(o.vx, 0.0, 0);
    /* the same at the wrap: counts 4095 and 0 */
    ref_reset(&r);
    for (k = 0; k < 4000; k++) {
        obs_sample_t s = sample_dq(&p, 0.0, 0.0, (uint16_t)(k % 2 == 0 ? 4095 : 0), 0);
        ref_step(&r, &s, &o);
        nonzero += o.wm != 0.0;
        flagged += (o.flags & OBS_ST_ANGLE_JUMP) != 0;
    }
    CHECK_EQ_INT(nonzero, 0);
    CHECK_EQ_INT(flagged, 0);
}

TEST(ref_pll_glitch_and_relock)
{
    params_t p;
    ref_t r;
    est_t o;
    const double w = 30.0;
    double ts, xi_before = 0.0;
    int k, jump_samples = 0, last_jump = -1;
    params_defaults(&p);
    ts = 1.0 / p.sensing_pwm_hz;
    CHECK(ref_init(&r, &p) == 0);
    for (k = 0; k < 6000; k++) {
        double theta = w * k * ts;
        obs_sample_t s;
        if (k == 4000) {
            theta += 1.0;   /* one glitch sample */
        }
        if (k >= 5000) {
            theta += 2.0;   /* a lasting re-reference of the sensor */
        }
        s = sample_dq(&p, 0.0, 0.0, angle_count(&p, theta), 0);
        if (k == 4000) {
            xi_before = r.xi_radps;
        }
        ref_step(&r, &s, &o);
        if (o.flags & OBS_ST_ANGLE_JUMP) {
            jump_samples++;
            last_jump = k;
        }
        if (k == 4000) {
            CHECK(o.flags & OBS_ST_ANGLE_JUMP);
            CHECK_NEAR(r.e_rad, 0.0, 0);
            CHECK_NEAR(r.xi_radps, xi_before, 0);   /* coasted: e = 0 */
            CHECK_NEAR(r.w_hat_radps, xi_before, 0);
        }
    }
    /* 1 glitch + 8 samples until the re-lock at sample 5007 */
    CHECK_EQ_INT(jump_samples, 9);
    CHECK_EQ_INT(last_jump, 5007);
    CHECK_NEAR(o.wm, w, 1.0);
}

TEST(ref_pll_locks_at_speed)
{
    /* Started with the rotor turning (docs/observer.md step 2): the second sample seeds xi with
     * the step between the first two, whole counts per sample (26 counts = 797.8 rad/s for 800,
     * 13 = 399 for 400, 3 = 92 for 100 at 12 bits and 20 kHz), then the loop pulls the rest in
     * without a jump: within 1 % at the second sample from 400 and 800 rad/s, within the 2 %
     * settling time of the loop (17 ms, ref_pll_speed_step_response) plus the seed's 8 % from
     * 100 rad/s: 25 ms. Before the seeding these took 43, 311 and 1158 ms. */
    static const double speeds[] = { 100.0, 400.0, 800.0, -800.0 };
    params_t p;
    size_t i;
    params_defaults(&p);
    for (i = 0; i < sizeof speeds / sizeof speeds[0]; i++) {
        ref_t r;
        est_t o;
        double w = speeds[i], ts = 1.0 / p.sensing_pwm_hz, seed = 0.0;
        int k, n = (int)(0.2 / ts), jumps = 0, last_out = 0;
        CHECK(ref_init(&r, &p) == 0);
        for (k = 0; k < n; k++) {
            obs_sample_t s = sample_dq(&p, 0.0, 0.0, angle_count(&p, 2.0 + w * k * ts), 0);
            ref_step(&r, &s, &o);
            jumps += (o.flags & OBS_ST_ANGLE_JUMP) != 0;
            if (k == 1) {
                seed = r.w_hat_radps;
            }
            if (fabs(o.wm - w) > 0.01 * fabs(w)) {
                last_out = k + 1;
            }
        }
        CHECK_EQ_INT(jumps, 0);
        /* the seed is a whole number of counts per sample, within one of the speed */
        CHECK_NEAR(fmod(fabs(seed) * ts / (2.0 * PI / 4096.0) + 0.5, 1.0), 0.5, 1e-9);
        CHECK_NEAR(seed, w, 2.0 * PI / 4096.0 / ts);
        CHECK(last_out * ts <= (fabs(w) < 200.0 ? 0.025 : 2.0 * ts));
    }
    {
        /* a start at rest seeds 0, also with the sensor toggling one count */
        ref_t r;
        est_t o;
        int k;
        CHECK(ref_init(&r, &p) == 0);
        for (k = 0; k < 2; k++) {
            obs_sample_t s = sample_dq(&p, 0.0, 0.0, (uint16_t)(300 + k), 0);
            ref_step(&r, &s, &o);
        }
        CHECK_NEAR(r.xi_radps, 0.0, 0);
        CHECK_NEAR(o.wm, 0.0, 0);
    }
}

TEST(ref_pll_jump_threshold)
{
    /* e_jump = wmax Ts + 4 LSB = 1000 * 50e-6 + 4 * 2 pi / 4096 = 0.05614 rad = 36.6 counts:
     * from rest a step of 36 counts is motion, 37 counts a jump. */
    params_t p;
    ref_t r;
    est_t o;
    int k, step;
    params_defaults(&p);
    CHECK(ref_init(&r, &p) == 0);
    for (step = 36; step <= 37; step++) {
        obs_sample_t s = sample_dq(&p, 0.0, 0.0, 2000, 0);
        ref_reset(&r);
        for (k = 0; k < 100; k++) {
            ref_step(&r, &s, &o);
        }
        s.theta_cnt = (uint16_t)(2000 + step);
        ref_step(&r, &s, &o);
        CHECK_EQ_INT((o.flags & OBS_ST_ANGLE_JUMP) != 0, step == 37);
        /* backwards too */
        ref_reset(&r);
        s.theta_cnt = 2000;
        for (k = 0; k < 100; k++) {
            ref_step(&r, &s, &o);
        }
        s.theta_cnt = (uint16_t)(2000 - step);
        ref_step(&r, &s, &o);
        CHECK_EQ_INT((o.flags & OBS_ST_ANGLE_JUMP) != 0, step == 37);
    }
}

TEST(ref_pll_speed_limit)
{
    params_t p;
    ref_t r;
    est_t o;
    double ts, theta = 0.0, w = 0.0, peak = 0.0;
    int k, limited = 0;
    params_defaults(&p);
    p.sensing_max_speed_radps = 100.0;
    ts = 1.0 / p.sensing_pwm_hz;
    CHECK(ref_init(&r, &p) == 0);
    for (k = 0; k < (int)(0.3 / ts); k++) {
        w += 500.0 * ts;   /* to 150 rad/s */
        theta += w * ts;
        {
            obs_sample_t s = sample_dq(&p, 0.0, 0.0, angle_count(&p, theta), 0);
            ref_step(&r, &s, &o);
        }
        limited += (o.flags & OBS_ST_SPEED_LIMIT) != 0;
        peak = fmax(peak, fabs(o.wm));
        CHECK(!(o.flags & OBS_ST_SPEED_LIMIT) || w > 99.0);
    }
    CHECK(limited > 0);
    CHECK(peak <= 100.0);
}

/* ---- currents ------------------------------------------------------------------------------- */

TEST(ref_dq_invariant_to_common_rotation)
{
    /* Adding the same offset to theta_e and rotating the current vector by it leaves id, iq:
     * the two samples differ only by ADC rounding (<= 1.37 LSB each way, so 3 LSB apart). */
    params_t p;
    const double vec[][2] = { { 300.0, 0.0 }, { -200.0, 450.0 }, { 0.0, -600.0 } };
    const uint16_t th0[] = { 0, 77, 1000, 2345, 4000 };
    const uint16_t dth[] = { 1, 13, 512, 1111 };
    size_t a, b, c;
    int three;
    params_defaults(&p);
    for (three = 0; three < 2; three++) {
        for (a = 0; a < 3; a++) {
            for (b = 0; b < 5; b++) {
                for (c = 0; c < 4; c++) {
                    ref_t r1, r2;
                    est_t o1, o2;
                    /* the electrical angles the counts stand for: cell centres */
                    double th_e0 = 4.0 * 2.0 * PI * (th0[b] + 0.5) / 4096.0;
                    double th_e1 = 4.0 * 2.0 * PI * ((th0[b] + dth[c]) % 4096 + 0.5) / 4096.0;
                    /* the same stator-frame vector, then rotated by the offset */
                    double mag = hypot(vec[a][0], vec[a][1]);
                    double ang = atan2(vec[a][1], vec[a][0]) + th_e0;
                    obs_sample_t s1, s2;
                    double ial = mag * cos(ang), ibe = mag * sin(ang), rot = th_e1 - th_e0;
                    double ial2 = ial * cos(rot) - ibe * sin(rot), ibe2 = ial * sin(rot) + ibe * cos(rot);
                    memset(&s1, 0, sizeof s1);
                    s1.ia_cnt = adc_count(&p, ial);
                    s1.ib_cnt = adc_count(&p, -0.5 * ial + 0.5 * sqrt(3.0) * ibe);
                    s1.ic_cnt = adc_count(&p, -0.5 * ial - 0.5 * sqrt(3.0) * ibe);
                    s1.theta_cnt = th0[b];
                    s1.three_phase = (uint16_t)three;
                    s2 = s1;
                    s2.ia_cnt = adc_count(&p, ial2);
                    s2.ib_cnt = adc_count(&p, -0.5 * ial2 + 0.5 * sqrt(3.0) * ibe2);
                    s2.ic_cnt = adc_count(&p, -0.5 * ial2 - 0.5 * sqrt(3.0) * ibe2);
                    s2.theta_cnt = (uint16_t)((th0[b] + dth[c]) % 4096);
                    CHECK(ref_init(&r1, &p) == 0);
                    CHECK(ref_init(&r2, &p) == 0);
                    ref_step(&r1, &s1, &o1);
                    ref_step(&r2, &s2, &o2);
                    CHECK_NEAR(o1.id, o2.id, 3.0 * adc_lsb_a(&p));
                    CHECK_NEAR(o1.iq, o2.iq, 3.0 * adc_lsb_a(&p));
                    /* and both are the rotor-frame vector */
                    CHECK_NEAR(o1.id, vec[a][0], 1.5 * adc_lsb_a(&p));
                    CHECK_NEAR(o1.iq, vec[a][1], 1.5 * adc_lsb_a(&p));
                }
            }
        }
    }
}

TEST(ref_dq_constant_in_rotor_frame_at_speed)
{
    params_t p;
    ref_t r;
    est_t o;
    double ts, max_err = 0.0;
    int k, three;
    params_defaults(&p);
    ts = 1.0 / p.sensing_pwm_hz;
    for (three = 0; three < 2; three++) {
        CHECK(ref_init(&r, &p) == 0);
        for (k = 0; k < 4000; k++) {
            uint16_t th = angle_count(&p, 700.0 * k * ts);   /* 700 rad/s: 446 Hz electrical */
            obs_sample_t s = sample_dq(&p, -180.0, 420.0, th, three);
            ref_step(&r, &s, &o);
            max_err = fmax(max_err, fmax(fabs(o.id + 180.0), fabs(o.iq - 420.0)));
            CHECK(!(o.flags & OBS_ST_INPUT_SAT));
        }
    }
    CHECK(max_err < 1.5 * adc_lsb_a(&p));
}

TEST(ref_input_saturation)
{
    params_t p;
    ref_t r;
    est_t o;
    obs_sample_t s;
    double ifs, th, ia, ib, ibe;
    params_defaults(&p);
    ifs = p.sensing_current_full_scale_a;
    th = p.motor_poles / 2.0 * 2.0 * PI * 0.5 / 4096.0;   /* theta_e of count 0: its cell centre */
    CHECK(ref_init(&r, &p) == 0);
    /* a mid-range sample: no flag */
    s = sample_dq(&p, 100.0, 200.0, 10, 0);
    ref_step(&r, &s, &o);
    CHECK(!(o.flags & OBS_ST_INPUT_SAT));
    /* an ADC count at either rail, with every transformed current inside the Q15 range
     * (ib = -/+400 A keeps i_beta = (ia + 2 ib) / sqrt(3) near 115 A) */
    memset(&s, 0, sizeof s);
    s.ia_cnt = 0;
    s.ib_cnt = adc_count(&p, 400.0);
    ref_step(&r, &s, &o);
    CHECK(o.flags & OBS_ST_INPUT_SAT);
    CHECK_NEAR(o.id, -ifs, 1e-9);
    s.ia_cnt = 4095;
    s.ib_cnt = adc_count(&p, -400.0);
    ref_step(&r, &s, &o);
    CHECK(o.flags & OBS_ST_INPUT_SAT);
    ia = ifs * 2047.0 / 2048.0;
    ib = ((double)s.ib_cnt - 2048.0) / 2048.0 * ifs;
    ibe = (ia + 2.0 * ib) / sqrt(3.0);
    CHECK_NEAR(o.id, ia * cos(th) + ibe * sin(th), 1e-9);   /* (1), inside the Q15 range */
    s.ia_cnt = 4094;
    ref_step(&r, &s, &o);
    CHECK(!(o.flags & OBS_ST_INPUT_SAT));
    /* ia = ib = 0.8 I_fs: i_beta = 2.4 I_fs / sqrt(3) = 1.39 I_fs is limited to the Q17 range,
     * [-I_fs, I_fs (1 - 2^-17)]; then iq = -i_alpha sin + i_beta cos is inside the Q15 one */
    memset(&s, 0, sizeof s);
    s.ia_cnt = s.ib_cnt = adc_count(&p, 0.8 * ifs);
    s.theta_cnt = 0;
    ref_step(&r, &s, &o);
    CHECK(o.flags & OBS_ST_INPUT_SAT);
    ia = ((double)s.ia_cnt - 2048.0) / 2048.0 * ifs;
    CHECK_NEAR(o.iq, -ia * sin(th) + ifs * 131071.0 / 131072.0 * cos(th), 1e-9);
    s.ia_cnt = s.ib_cnt = adc_count(&p, -0.8 * ifs);
    ref_step(&r, &s, &o);
    CHECK(o.flags & OBS_ST_INPUT_SAT);
    ia = ((double)s.ia_cnt - 2048.0) / 2048.0 * ifs;
    CHECK_NEAR(o.iq, -ia * sin(th) - ifs * cos(th), 1e-9);
}

TEST(ref_zero_sequence_dropped)
{
    params_t p;
    ref_t r;
    est_t o;
    obs_sample_t s;
    params_defaults(&p);
    CHECK(ref_init(&r, &p) == 0);
    s = sample_dq(&p, 0.0, 300.0, 500, 1);
    ref_step(&r, &s, &o);
    /* +30 A on every phase (i0 = 30 A): id, iq unchanged (Clarke drops i0), no status bit
     * (the diagnosis' current sum is what checks i0) */
    {
        double iq_before = o.iq, id_before = o.id;
        uint16_t add = (uint16_t)floor(30.0 / adc_lsb_a(&p) + 0.5);
        s.ia_cnt = (uint16_t)(s.ia_cnt + add);
        s.ib_cnt = (uint16_t)(s.ib_cnt + add);
        s.ic_cnt = (uint16_t)(s.ic_cnt + add);
        ref_step(&r, &s, &o);
        CHECK(!(o.flags & (OBS_ST_INPUT_SAT | 0x10u)));   /* bit 4: once I0_NONZERO */
        CHECK_NEAR(o.iq, iq_before, 1e-9);
        CHECK_NEAR(o.id, id_before, 1e-9);
    }
}
